#!/usr/bin/env bash
# Regenerate the README's rare-event numbers (analysis/study/rare_event_vs_mc.md,
# rare_event_lyapunov.md, rare_event_spread.md): the 10^6-run Monte Carlo reference (about
# 16 min on 2 cores), 130 independent subset estimates of the same cell at N = 1000, 2000 and
# 4000 (about 15 min), the Lyapunov headline with 20 repetitions per noise level (1.5 M runs,
# about 10 min) and the spread of single estimates at two more Lyapunov cells (20 repetitions
# each, about 4 min). `--lyapunov` runs only the last two.
#   bash analysis/rare_event_study.sh [OUT_ROOT]
set -euo pipefail
cd "$(dirname "$0")/.."
only_lyapunov=0
if [ "${1:-}" = "--lyapunov" ]; then only_lyapunov=1; shift; fi
root=${1:-out/rare_event_study}
cargo build --release --locked --quiet
S=target/release/skidlab
o=analysis/study
mkdir -p "$root"
# A search directory's run, resumed until complete.
search() { # FILE DIR
  [ -f "$2/_rare_event.json" ] && grep -q '"status": "complete"' "$2/_rare_event.json" \
    || $S run "$1" --quiet --out "$2" --resume
}
if [ "$only_lyapunov" = 0 ]; then
[ -f "$root/mc/_manifest-s0001of0001.json" ] && grep -q '"status": "complete"' "$root/mc/_manifest-s0001of0001.json" \
  || $S run experiments/rare_event_dfl_mc.toml --quiet --out "$root/mc" --resume
$S summarize "$root/mc" --format json > "$root/mc.json"
# Subset estimates of the same cell at three sample sizes per level (N = 1000, 2000, 4000;
# 50, 50 and 30 seeds): the estimator's O(1/N) bias shows as a mean that closes on the Monte
# Carlo value as N grows.
: > "$o/rare_event_vs_mc.md"
for nk in 1000:50 2000:50 4000:30; do
  n=${nk%%:*} k=${nk##*:}
  for s in $(seq 1 "$k"); do
    d="$root/n${n}_$s"
    sed "s/^seed = 1$/seed = $s/; s/^samples_per_level = 1000$/samples_per_level = $n/" experiments/rare_event_dfl.toml > "$d.toml"
    [ -f "$d/_rare_event.json" ] && grep -q '"status": "complete"' "$d/_rare_event.json" \
      || $S run "$d.toml" --quiet --out "$d" --resume
    $S summarize "$d" --format json > "$d.json"
  done
  { echo "## N = $n runs per level"; echo; python3 analysis/rare_event_vs_mc.py "$root/mc.json" "$root"/n${n}_*.json; echo; } >> "$o/rare_event_vs_mc.md"
done
fi
# The headline: 20 independent estimates per noise level, pooled (the first table), then each
# estimate and its levels.
search experiments/rare_event_lyapunov.toml "$root/lyapunov"
$S summarize "$root/lyapunov" --format markdown > "$o/rare_event_lyapunov.md"
# The spread of one estimate against the δ it prints, at the headline's cells and two more.
: > "$o/rare_event_spread.md"
for f in rare_event_lyapunov_n500 rare_event_lyapunov_fast_loop; do
  search "experiments/$f.toml" "$root/$f"
done
for f in lyapunov rare_event_lyapunov_n500 rare_event_lyapunov_fast_loop; do
  { echo "## $f"; echo; $S summarize "$root/$f" --format json | python3 analysis/rare_event_spread.py; echo; } >> "$o/rare_event_spread.md"
done
echo "tables in $o/"
