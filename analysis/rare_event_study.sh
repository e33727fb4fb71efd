#!/usr/bin/env bash
# Regenerate the README's rare-event numbers (analysis/study/rare_event_vs_mc.md, rare_event_lyapunov.md): the 10^6-run Monte Carlo reference (about
# 16 min on 2 cores), 50 independent subset estimates of the same cell (about 4 min), and the
# Lyapunov headline (about 1 min).
#   bash analysis/rare_event_study.sh [OUT_ROOT]
set -euo pipefail
cd "$(dirname "$0")/.."
root=${1:-out/rare_event_study}
cargo build --release --locked --quiet
S=target/release/skidlab
o=analysis/study
mkdir -p "$root"
[ -f "$root/mc/_manifest-s0001of0001.json" ] && grep -q '"status": "complete"' "$root/mc/_manifest-s0001of0001.json" \
  || $S run experiments/rare_event_dfl_mc.toml --quiet --out "$root/mc" --resume
$S summarize "$root/mc" --format json > "$root/mc.json"
for s in $(seq 1 50); do
  sed "s/^seed = 1$/seed = $s/" experiments/rare_event_dfl.toml > "$root/rep_$s.toml"
  [ -f "$root/rep_$s/_rare_event.json" ] && grep -q '"status": "complete"' "$root/rep_$s/_rare_event.json" \
    || $S run "$root/rep_$s.toml" --quiet --out "$root/rep_$s" --resume
  $S summarize "$root/rep_$s" --format json > "$root/rep_$s.json"
done
python3 analysis/rare_event_vs_mc.py "$root/mc.json" "$root"/rep_*.json > "$o/rare_event_vs_mc.md"
[ -f "$root/lyapunov/_rare_event.json" ] && grep -q '"status": "complete"' "$root/lyapunov/_rare_event.json" \
  || $S run experiments/rare_event_lyapunov.toml --quiet --out "$root/lyapunov" --resume
$S summarize "$root/lyapunov" --format markdown > "$o/rare_event_lyapunov.md"
echo "tables in $o/"
