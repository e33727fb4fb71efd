#!/usr/bin/env bash
# Regenerate the README's rare-event numbers (analysis/study/rare_event_vs_mc.md,
# rare_event_lyapunov.md, rare_event_spread.md): the 10^6-run Monte Carlo reference (about
# 16 min on 2 cores), 130 independent subset estimates of the same cell at N = 1000, 2000 and
# 4000 (about 15 min), the Lyapunov headline with 20 repetitions per noise level (1.5 M runs,
# about 10 min) and the spread of single estimates at two more Lyapunov cells (20 repetitions
# each, about 4 min), and the thinned sampler (moves_per_sample = 10) at four of those cells
# (20 repetitions each, about 30 min). `--lyapunov` runs only the last three. `--samplers`
# runs only the sampler settings tried at the headline's 2σ cell
# (analysis/study/rare_event_samplers.md, 20 repetitions each, about 30 min).
#   bash analysis/rare_event_study.sh [--lyapunov | --samplers] [OUT_ROOT]
set -euo pipefail
cd "$(dirname "$0")/.."
only_lyapunov=0 only_samplers=0
if [ "${1:-}" = "--lyapunov" ]; then only_lyapunov=1; shift; fi
if [ "${1:-}" = "--samplers" ]; then only_samplers=1; shift; fi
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
if [ "$only_samplers" = 1 ]; then
  # The headline's 2σ cell (Lissajous, 20 ms hold, 50 ms delay) under each sampler setting,
  # 20 repetitions each: "N:p0:max_levels:extra [rare_event] lines (\n-separated)".
  : > "$o/rare_event_samplers.md"
  for v in "3000:0.1:12:" "1000:0.1:12:" "1000:0.1:12:target_acceptance = 0.2" \
           "1000:0.1:12:target_acceptance = 0.1" "1000:0.1:12:correlation = 0.95\ntarget_acceptance = 0.0" \
           "1000:0.25:16:" "1000:0.5:30:" "3000:0.1:12:block_fraction = 0.1" \
           "1000:0.1:12:moves_per_sample = 3" "1000:0.1:12:moves_per_sample = 5" \
           "1000:0.1:12:moves_per_sample = 10"; do
    IFS=: read -r n p0 ml extra <<< "$v"
    tag="n${n}_p${p0}_$(printf '%s' "$extra" | tr -c 'a-z0-9.' '_')"
    f="$root/samplers_$tag.toml"
    sed "s/^noise_scale = .*/noise_scale = { values = [2.0] }/; s/^samples_per_level = 3000/samples_per_level = $n/; s/^level_probability = 0.1/level_probability = $p0/; s/^max_levels = 12/max_levels = $ml/; s/^repetitions = 20/repetitions = 20\n$extra/" \
      experiments/rare_event_lyapunov.toml > "$f"
    search "$f" "$root/samplers_$tag"
    { echo "## N = $n, p0 = $p0, max_levels = $ml${extra:+, $(printf '%b' "$extra" | tr '\n' ',' | sed 's/,$//; s/,/, /g')}"; echo
      $S summarize "$root/samplers_$tag" --format json | python3 analysis/rare_event_spread.py; echo; } >> "$o/rare_event_samplers.md"
  done
  echo "table in $o/rare_event_samplers.md"
  exit 0
fi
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
for f in rare_event_lyapunov_n500 rare_event_lyapunov_fast_loop rare_event_lyapunov_thinned; do
  search "experiments/$f.toml" "$root/$f"
done
# The fast-loop cell under the thinned sampler of rare_event_lyapunov_thinned.toml (N = 1000,
# ten moves per sample).
sed 's/^samples_per_level = 2000/samples_per_level = 1000\nmoves_per_sample = 10/; s/^name = "rare-event-lyapunov-fast-loop"/name = "rare-event-lyapunov-fast-loop-thinned"/' \
  experiments/rare_event_lyapunov_fast_loop.toml > "$root/rare_event_lyapunov_fast_loop_thinned.toml"
search "$root/rare_event_lyapunov_fast_loop_thinned.toml" "$root/rare_event_lyapunov_fast_loop_thinned"
for f in lyapunov rare_event_lyapunov_n500 rare_event_lyapunov_fast_loop rare_event_lyapunov_thinned rare_event_lyapunov_fast_loop_thinned; do
  { echo "## $f"; echo; $S summarize "$root/$f" --format json | python3 analysis/rare_event_spread.py; echo; } >> "$o/rare_event_spread.md"
done
echo "tables in $o/"
