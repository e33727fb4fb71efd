#!/usr/bin/env bash
# One shard of a skidlab sweep per array task. Submit with submit.sh, or by hand:
#   sbatch --array=0-15 experiments/slurm/sweep.sbatch EXPERIMENT.toml OUT_DIR
# Every task writes into the same OUT_DIR (part and manifest names carry the shard), takes its
# shard from SLURM_ARRAY_TASK_ID/_MIN/_COUNT (`--shard slurm`), and always passes --resume, so a
# task that Slurm requeues (node failure, preemption, `scontrol requeue`) continues its shard
# instead of starting over. Results do not depend on the number of tasks or threads.
# In an adaptive chain (submit.sh --adaptive), SKIDLAB_ROUND=R makes the array one round's
# shards (`--round R`); adaptive_plan.sbatch submits it.
#SBATCH --job-name=skidlab-sweep
#SBATCH --cpus-per-task=1
#SBATCH --requeue
#SBATCH --open-mode=append
#SBATCH --output=skidlab-sweep-%A_%a.out
# SIGTERM to this script 120 s before the time limit: the task writes its chunk in flight and
# requeues itself (below), so a shard longer than the limit continues in the next allocation.
#SBATCH --signal=B:TERM@120
#
# Stopping and requeueing: SIGTERM or SIGHUP (`scancel --signal=TERM`, preemption, the time-limit
# warning above) makes skidlab write the chunk in flight and exit with 128 + the signal; this
# script then requeues the task while it is still RUNNING, and the next start resumes the shard.
# A real `scancel JOBID` cancels (the job is CANCELLING, not requeued); set SKIDLAB_NO_REQUEUE=1
# to never requeue from here.
set -euo pipefail
exp=${1:?usage: sbatch --array=0-N-1 sweep.sbatch EXPERIMENT.toml OUT_DIR}
out=${2:?usage: sbatch --array=0-N-1 sweep.sbatch EXPERIMENT.toml OUT_DIR}
skidlab=${SKIDLAB:-skidlab}
echo "task ${SLURM_ARRAY_TASK_ID:-?} of ${SLURM_ARRAY_TASK_COUNT:-?}${SKIDLAB_ROUND:+ of round $SKIDLAB_ROUND} (restart ${SLURM_RESTART_COUNT:-0}) on $(hostname)"
round_args=()
[ -n "${SKIDLAB_ROUND:-}" ] && round_args=(--round "$SKIDLAB_ROUND")
# SKIDLAB_RUN_ARGS: extra `skidlab run` flags, e.g. "--chunk-runs 500".
# shellcheck disable=SC2086
"$skidlab" run "$exp" --out "$out" --shard slurm --resume --quiet --threads "${SLURM_CPUS_PER_TASK:-1}" "${round_args[@]}" ${SKIDLAB_RUN_ARGS:-} &
pid=$!
# Slurm may signal only this shell (`scancel --batch`, `--signal=B:`): pass the signal on. (When
# it signals every process of the job, skidlab takes the repeated SIGTERM as the same request.)
trap 'kill -TERM "$pid" 2>/dev/null || true' TERM
trap 'kill -HUP "$pid" 2>/dev/null || true' HUP
trap 'kill -INT "$pid" 2>/dev/null || true' INT
set +e
while :; do
  wait "$pid"
  rc=$?
  kill -0 "$pid" 2>/dev/null || break # `wait` returns early when a trapped signal arrives
done
set -e
# This task's own id: `ARRAYID_TASK`. Not $SLURM_JOB_ID, which for one task of every array (the
# one whose job id is the array's) names the whole array, so requeueing it would requeue them all.
self_id=${SLURM_JOB_ID:-}
if [ -n "${SLURM_ARRAY_JOB_ID:-}" ] && [ -n "${SLURM_ARRAY_TASK_ID:-}" ]; then
  self_id="${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
fi
if { [ "$rc" -eq 143 ] || [ "$rc" -eq 129 ]; } && [ -z "${SKIDLAB_NO_REQUEUE:-}" ] && [ -n "$self_id" ]; then
  state=$(scontrol show job "$self_id" 2>/dev/null | grep -Eo 'JobState=[A-Z_]+' | head -n 1 || true)
  if [ "$state" = "JobState=RUNNING" ]; then
    echo "skidlab stopped by a signal (exit $rc) after writing its chunk in flight; requeueing task ${SLURM_ARRAY_TASK_ID:-?} ($self_id) to resume"
    scontrol requeue "$self_id" || true
  fi
fi
exit "$rc"
