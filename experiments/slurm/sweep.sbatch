#!/usr/bin/env bash
# One shard of a skidlab sweep per array task. Submit with submit.sh, or by hand:
#   sbatch --array=0-15 experiments/slurm/sweep.sbatch EXPERIMENT.toml OUT_DIR
# Every task writes into the same OUT_DIR (part and manifest names carry the shard), takes its
# shard from SLURM_ARRAY_TASK_ID/_MIN/_COUNT (`--shard slurm`), and always passes --resume, so a
# task that Slurm requeues (node failure, preemption, `scontrol requeue`) continues its shard
# instead of starting over. Results do not depend on the number of tasks or threads.
#SBATCH --job-name=skidlab-sweep
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=skidlab-sweep-%A_%a.out
set -euo pipefail
exp=${1:?usage: sbatch --array=0-N-1 sweep.sbatch EXPERIMENT.toml OUT_DIR}
out=${2:?usage: sbatch --array=0-N-1 sweep.sbatch EXPERIMENT.toml OUT_DIR}
skidlab=${SKIDLAB:-skidlab}
echo "task ${SLURM_ARRAY_TASK_ID:-?} of ${SLURM_ARRAY_TASK_COUNT:-?} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname)"
# SKIDLAB_RUN_ARGS: extra `skidlab run` flags, e.g. "--chunk-runs 500".
# shellcheck disable=SC2086
exec "$skidlab" run "$exp" --out "$out" --shard slurm --resume --quiet --threads "${SLURM_CPUS_PER_TASK:-1}" ${SKIDLAB_RUN_ARGS:-}
