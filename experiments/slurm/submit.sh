#!/usr/bin/env bash
# Submit a skidlab sweep as a Slurm job array of N shards plus a dependent summary job.
#   experiments/slurm/submit.sh EXPERIMENT.toml OUT_DIR N [extra sbatch options...]
# Prints the two job ids. Set SKIDLAB to the skidlab binary if it is not on PATH on the nodes,
# and SKIDLAB_RUN_ARGS to pass extra flags to `skidlab run` (e.g. "--chunk-runs 500");
# OUT_DIR must be on a filesystem every node sees.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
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
array=$(sbatch --parsable --export=ALL,SKIDLAB="$skidlab" --array=0-$((n - 1)) "$@" "$here/sweep.sbatch" "$exp" "$out")
array=${array%%;*}
summary=$(sbatch --parsable --export=ALL,SKIDLAB="$skidlab" --dependency=afterok:"$array" "$@" "$here/summarize.sbatch" "$out")
echo "array job $array ($n shards), summary job ${summary%%;*} → $out"
