#!/usr/bin/env bash
# Regenerate the README's study tables: run every shipped sweep (about 6 minutes on 2 cores,
# release build) and write the summaries the README quotes into analysis/study/.
#   bash analysis/study.sh [OUT_ROOT]
set -euo pipefail
cd "$(dirname "$0")/.."
root=${1:-out/study}
cargo build --release --locked --quiet
S=target/release/skidlab
for f in paper delay_hold noise_scale d0_error mass_error torque_limit friction; do
  [ -f "$root/$f/_manifest-s0001of0001.json" ] && grep -q '"status": "complete"' "$root/$f/_manifest-s0001of0001.json" \
    || $S run "experiments/$f.toml" --quiet --out "$root/$f" --resume
done
o=analysis/study
$S paper --markdown > "$o/paper_default.md"
$S paper --markdown --robot alternative > "$o/paper_alternative.md"
$S summarize "$root/paper" --format markdown --by controller,reference,noise_scale,hold_s,delay_s > "$o/paper_sweep.md"
$S summarize "$root/delay_hold" --format markdown --boundary delay_s > "$o/delay_hold.md"
$S summarize "$root/noise_scale" --format markdown --boundary noise_scale > "$o/noise_scale.md"
$S summarize "$root/torque_limit" --format markdown --boundary torque_limit_nm --descending > "$o/torque_limit.md"
$S summarize "$root/friction" --format markdown > "$o/friction.md"
$S summarize "$root/mass_error" --format markdown --boundary mass_error > "$o/mass_error.md"
$S summarize "$root/d0_error" --format markdown > "$o/d0_error.md"
# The generated figures only (the report's screenshot is kept).
find "$o/figures" -type f \( -name "*.svg" -o -name "*.png" \) ! -name report_screenshot.png -delete
$S summarize "$root/delay_hold" --plots "$o/figures" --heatmap delay_s,hold_s --rms-vs delay_s --hue hold_s > /dev/null
$S report "$root/delay_hold" --out "$o/report.html"
# Which uncertainty matters: the Sobol' indices of experiments/sensitivity.toml (147 456 runs).
[ -f "$root/sensitivity/_manifest-s0001of0001.json" ] && grep -q '"status": "complete"' "$root/sensitivity/_manifest-s0001of0001.json" \
  || $S run experiments/sensitivity.toml --quiet --out "$root/sensitivity" --resume
$S sensitivity "$root/sensitivity" --format markdown > "$o/sensitivity.md"
$S sensitivity "$root/sensitivity" --plots "$root/sobol_figures" > /dev/null
cp "$root/sobol_figures/sobol_failed.png" "$o/figures/sobol_failed.png"
# Adaptive sweeps: the noise and delay margins found by the boundary search, and the uniform
# grid that gives one of them the same resolution (analysis/margins_grid_check.py compares).
for f in margins_noise margins_delay; do
  [ -f "$root/$f/_adaptive.json" ] && grep -q '"status": "complete"' "$root/$f/_adaptive.json" \
    || $S run "experiments/$f.toml" --quiet --out "$root/$f" --resume
  $S summarize "$root/$f" --format markdown > "$o/$f.md"
done
[ -f "$root/margins_delay_grid/_manifest-s0001of0001.json" ] && grep -q '"status": "complete"' "$root/margins_delay_grid/_manifest-s0001of0001.json" \
  || $S run experiments/margins_delay_grid.toml --quiet --out "$root/margins_delay_grid" --resume
$S summarize "$root/margins_delay_grid" --format csv > "$root/margins_delay_grid.csv"
$S summarize "$root/margins_delay" --format json > "$root/margins_delay.json"
python3 analysis/margins_grid_check.py "$root/margins_delay_grid.csv" "$root/margins_delay.json" lyapunov 0.005 > "$o/margins_grid_check.md"
# The paper's cells with the example's third law (examples/custom_controller.rs).
cargo build --release --locked --quiet --example custom_controller
E=target/release/examples/custom_controller
[ -f "$root/three_laws/_manifest-s0001of0001.json" ] && grep -q '"status": "complete"' "$root/three_laws/_manifest-s0001of0001.json" \
  || $E run experiments/three_laws.toml --quiet --out "$root/three_laws" --resume
$E summarize "$root/three_laws" --format markdown --by controller,reference,noise_scale,hold_s,delay_s > "$o/three_laws.md"
echo "tables in $o/"
