#!/usr/bin/env bash
# Submit a skidlab sweep as a Slurm job array of N shards plus a dependent summary job.
#   experiments/slurm/submit.sh EXPERIMENT.toml OUT_DIR N [extra sbatch options...]
# Prints the two job ids.
#   experiments/slurm/submit.sh --adaptive EXPERIMENT.toml OUT_DIR N [extra sbatch options...]
# An adaptive sweep ([adaptive] in the file) as a chain: a small planning job plans round 0,
# submits it as an array of up to N shards and, depending on it, another planning job for the
# next round, until no round is needed; then it checks and summarises. Prints the first
# planning job's id; the chain writes its job ids to OUT_DIR/_slurm_chain.log. Set SKIDLAB to the skidlab binary if it is not on PATH on the nodes,
# and SKIDLAB_RUN_ARGS to pass extra flags to `skidlab run` (e.g. "--chunk-runs 500");
# OUT_DIR must be on a filesystem every node sees.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
adaptive=""
if [ "${1:-}" = "--adaptive" ]; then
  adaptive=1
  shift
fi
exp=${1:?usage: submit.sh EXPERIMENT.toml OUT_DIR N [sbatch options]}
out=${2:?usage: submit.sh EXPERIMENT.toml OUT_DIR N [sbatch options]}
n=${3:?usage: submit.sh EXPERIMENT.toml OUT_DIR N [sbatch options]}
shift 3
skidlab=${SKIDLAB:-skidlab}
# Fail before submitting anything if the experiment file is invalid.
"$skidlab" plan "$exp" > /dev/null
exp=$(cd "$(dirname "$exp")" && pwd)/$(basename "$exp")
mkdir -p "$out"
out=$(cd "$out" && pwd)
if [ -n "$adaptive" ]; then
  grep -q '^\[adaptive\]' "$exp" || { echo "submit.sh --adaptive: $exp has no [adaptive] section" >&2; exit 2; }
  # The sbatch options reach every job of the chain.
  opts=$(printf '%q ' "$@")
  plan=$(SKIDLAB="$skidlab" SKIDLAB_SBATCH_OPTS="$opts" SKIDLAB_SLURM_DIR="$here" \
    sbatch --parsable --export=ALL "$@" "$here/adaptive_plan.sbatch" "$exp" "$out" "$n")
  echo "adaptive chain: planning job ${plan%%;*} (rounds of up to $n shards) → $out"
  exit 0
fi
array=$(sbatch --parsable --export=ALL,SKIDLAB="$skidlab" --array=0-$((n - 1)) "$@" "$here/sweep.sbatch" "$exp" "$out")
array=${array%%;*}
summary=$(sbatch --parsable --export=ALL,SKIDLAB="$skidlab" --dependency=afterok:"$array" "$@" "$here/summarize.sbatch" "$out")
echo "array job $array ($n shards), summary job ${summary%%;*} → $out"
