#!/usr/bin/env bash
# Runs after every array task succeeded (submit.sh adds --dependency=afterok:<array job>):
# checks that the shards form one complete sweep, then writes the summary tables.
#SBATCH --job-name=skidlab-summary
#SBATCH --cpus-per-task=1
#SBATCH --output=skidlab-summary-%j.out
set -euo pipefail
out=${1:?usage: sbatch summarize.sbatch OUT_DIR}
skidlab=${SKIDLAB:-skidlab}
"$skidlab" check "$out"
"$skidlab" summarize "$out" --format markdown --out "$out/summary.md"
"$skidlab" summarize "$out" --format csv --out "$out/summary.csv"
echo "summary written to $out/summary.md and $out/summary.csv"
