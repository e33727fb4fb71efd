#!/usr/bin/env bash
# One link of an adaptive sweep's Slurm chain (submit.sh --adaptive starts it): plan the next
# round from the rows already in OUT_DIR (`skidlab run --plan-next`, which also records it in
# OUT_DIR/_adaptive.json), submit it as a job array of up to N shards (sweep.sbatch with
# SKIDLAB_ROUND), and submit the next planning job to run after the array succeeds. When no
# round is needed, check and summarise instead. The plan of a round depends only on the rows
# of the rounds before it, so the chain's rows equal a local `skidlab run` of the same file.
#   sbatch adaptive_plan.sbatch EXPERIMENT.toml OUT_DIR N
#SBATCH --job-name=skidlab-plan
#SBATCH --cpus-per-task=1
#SBATCH --output=skidlab-plan-%j.out
set -euo pipefail
exp=${1:?usage: sbatch adaptive_plan.sbatch EXPERIMENT.toml OUT_DIR N}
out=${2:?usage: sbatch adaptive_plan.sbatch EXPERIMENT.toml OUT_DIR N}
n=${3:?usage: sbatch adaptive_plan.sbatch EXPERIMENT.toml OUT_DIR N}
# Slurm runs a copy of this script from its spool directory: submit.sh says where the scripts are.
here=${SKIDLAB_SLURM_DIR:?submit the chain with submit.sh --adaptive, which sets SKIDLAB_SLURM_DIR}
skidlab=${SKIDLAB:-skidlab}
# The user's sbatch options (submit.sh passes them quoted), for every job of the chain.
eval "opts=(${SKIDLAB_SBATCH_OPTS:-})"
line=$("$skidlab" run "$exp" --out "$out" --plan-next --quiet)
echo "plan: $line"
case "$line" in
  done*)
    "$skidlab" check "$out"
    "$skidlab" summarize "$out" --format markdown --out "$out/summary.md"
    "$skidlab" summarize "$out" --format csv --out "$out/summary.csv"
    echo "done $line" >> "$out/_slurm_chain.log"
    echo "summary written to $out/summary.md and $out/summary.csv"
    exit 0
    ;;
  round=*) ;;
  *) echo "unexpected plan line: $line" >&2; exit 1 ;;
esac
round=$(echo "$line" | sed -E 's/^round=([0-9]+) .*/\1/')
runs=$(echo "$line" | sed -E 's/.* runs=([0-9]+).*/\1/')
# No more shards than runs.
shards=$(( runs < n ? runs : n ))
# --export=ALL passes this job's environment on (SKIDLAB_SLURM_DIR, SKIDLAB_SBATCH_OPTS, …).
array=$(SKIDLAB_ROUND="$round" sbatch --parsable --export=ALL --array=0-$((shards - 1)) "${opts[@]}" "$here/sweep.sbatch" "$exp" "$out")
array=${array%%;*}
next=$(env -u SKIDLAB_ROUND sbatch --parsable --export=ALL --dependency=afterok:"$array" "${opts[@]}" "$here/adaptive_plan.sbatch" "$exp" "$out" "$n")
next=${next%%;*}
echo "round $round runs $runs shards $shards array $array plan $next" >> "$out/_slurm_chain.log"
echo "round $round: $runs runs in $shards shards (array job $array); next planning job $next"
