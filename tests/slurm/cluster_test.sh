#!/usr/bin/env bash
# A real single-node Slurm cluster on loopback runs a skidlab sweep as a 4-task job array,
# one task is requeued while it runs, a dependent job checks and summarises, and the merged rows
# must equal a local unsharded run bit for bit (wall time aside). Then an adaptive sweep runs as
# a chain of per-round arrays and planning jobs, and must equal its local run too.
#
#   tests/slurm/cluster_test.sh SKIDLAB_BINARY [EXAMPLE_BINARY]
#
# With EXAMPLE_BINARY (examples/custom_controller.rs built), a second, small array runs a
# three-law sweep through the same scripts with that binary, and its rows must equal the
# example's local run: a user's own law needs no change to the Slurm path.
#
# Installs Slurm from Debian's packages if needed. Everything runs inside a private network
# namespace that has only the loopback interface, so nothing can listen beyond 127.0.0.1, and
# every daemon started here is stopped by PID on exit, pass or fail.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
bin=$(realpath "${1:?usage: cluster_test.sh SKIDLAB_BINARY [EXAMPLE_BINARY]}")
example=${2:+$(realpath "$2")}

if ! command -v slurmctld >/dev/null || ! command -v slurmd >/dev/null || ! command -v sbatch >/dev/null || ! command -v ip >/dev/null; then
  echo "installing Slurm from Debian's packages"
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurmctld slurmd slurm-client iproute2 > /dev/null
fi

if [ -z "${SKIDLAB_IN_NETNS:-}" ]; then
  # Re-run inside a fresh network namespace (loopback only).
  exec env SKIDLAB_IN_NETNS=1 unshare --net -- "$0" "$bin" ${example:+"$example"}
fi
ip link set lo up
# glibc's getaddrinfo(AI_ADDRCONFIG), which Slurm uses to open its listening sockets, finds
# nothing when the only IPv4 address is 127.0.0.1; a second loopback address satisfies it.
ip addr add 127.0.0.2/8 dev lo

work=$(mktemp -d /tmp/skidlab-slurm.XXXXXX)
pids=()
cleanup() {
  local rc=$?
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [ "$rc" -ne 0 ]; then
    echo "--- slurmctld log (tail) ---"; tail -n 30 "$work/slurmctld.log" 2>/dev/null || true
    echo "--- slurmd log (tail) ---"; tail -n 30 "$work/slurmd.log" 2>/dev/null || true
    for f in "$work"/jobs/*.out; do [ -f "$f" ] && { echo "--- $f ---"; tail -n 20 "$f"; }; done
  fi
  rm -rf "$work"
  exit "$rc"
}
trap cleanup EXIT

host=$(hostname -s)
node=$(slurmd -C | head -n 1 | sed -e "s/^NodeName=[^ ]*/NodeName=$host/" -e 's/ RealMemory=[0-9]*//')
mkdir -p "$work/state" "$work/spool" "$work/jobs"
export SLURM_CONF="$work/slurm.conf"
cat > "$SLURM_CONF" <<CONF
ClusterName=skidlab-ci
SlurmctldHost=$host(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/none
CredType=cred/none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerParameters=batch_sched_delay=0
MpiDefault=none
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/slurmctld.log
SlurmdLogFile=$work/slurmd.log
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
JobAcctGatherType=jobacct_gather/none
MinJobAge=300
$node NodeAddr=127.0.0.1 State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF

slurmctld -D -c -f "$SLURM_CONF" > "$work/slurmctld.stdout" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$work/slurmd.stdout" 2>&1 &
pids+=($!)
ready=""
for _ in $(seq 100); do
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null || { echo "FAIL: a Slurm daemon exited at start"; exit 1; }; done
  if sinfo -h -o %T 2>/dev/null | grep -Eq '^(idle|mixed|allocated)'; then ready=1; break; fi
  sleep 0.2
done
[ -n "$ready" ] || { echo "FAIL: the node never became idle"; sinfo; exit 1; }
sinfo -h -o '%P %T %C' | sed 's/^/cluster: /'

# The sweep: 4 shards of a few seconds each (long enough for the loops below to catch a task
# mid-shard: at 0.2.0's speed a 20 s horizon at 5 ms steps finished a shard in half a second).
exp="$work/sweep.toml"
cat > "$exp" <<TOML
name = "slurm-ci"
seed = 2026
horizon_s = 40.0
step_s = 0.0025
replicates = 1200
[loop]
noise_scale = 1.0
hold_s = 0.01
[metrics]
stop_on_failure = false
[axes]
delay_s = { values = [0.0, 0.01] }
mass_error = { uniform = [-0.2, 0.2] }
TOML
out="$work/cluster-out"
cd "$work/jobs"
start=$(date +%s)
submitted=$(SKIDLAB="$bin" SKIDLAB_RUN_ARGS="--chunk-runs 40" "$repo/experiments/slurm/submit.sh" "$exp" "$out" 4 --chdir="$work/jobs" --output="$work/jobs/%x-%A_%a.out")
echo "$submitted"
array=$(echo "$submitted" | sed -E 's/^array job ([0-9]+).*/\1/')
summary=$(echo "$submitted" | sed -E 's/.*summary job ([0-9]+).*/\1/')

# Runs array task $1 has on disk, from its shard's manifest.
completed_runs() {
  local m="$out/_manifest-s$(printf %04d $(($1 + 1)))of0004.json"
  grep -Eo '"completed_runs": [0-9]+' "$m" 2>/dev/null | grep -Eo '[0-9]+$' || echo 0
}
# A requeued job waits out a begin-time delay (about two minutes) before it is eligible again;
# shorten it so the test does not idle, but not to zero: slurmd refuses a job whose credential
# is from the same second as its revocation ("Job credential revoked"), so restart 2 s later.
start_now() {
  for _ in $(seq 200); do
    if [ "$(squeue -h -j "$1" -o %r 2>/dev/null)" = "BeginTime" ]; then
      scontrol update JobId="$1" StartTime=now+2
      return
    fi
    sleep 0.05
  done
}

# Requeue one task while it runs, once it has written part of its shard.
requeued=""
for _ in $(seq 600); do
  running=$(squeue -h -j "$array" -t RUNNING -o %i 2>/dev/null | head -n 1)
  if [ -n "$running" ]; then
    task=${running##*_}
    done_runs=$(completed_runs "$task")
    if [ "$done_runs" -gt 0 ] && [ "$done_runs" -lt 1000 ]; then
      scontrol requeue "$running"
      requeued=$running
      start_now "$running"
      echo "requeued $running while it ran, after $done_runs of its 1200 runs"
      break
    fi
  fi
  sleep 0.05
done
[ -n "$requeued" ] || { echo "FAIL: never caught a task running to requeue"; exit 1; }

# Stop another task with SIGTERM, as scancel, preemption and time limits do: it must write the
# chunk in flight and exit 143 (128 + SIGTERM). Requeued after it stopped, it resumes its shard.
# Prefer the task whose job id is the array's own: its $SLURM_JOB_ID names the whole array, so a
# self-requeue by that id would requeue every task (a bug sweep.sbatch once had).
master=$(scontrol -o show job "$array" | grep -E "^JobId=$array " | grep -Eo 'ArrayTaskId=[0-9]+' | cut -d= -f2 || true)
termed=""
for _ in $(seq 2400); do
  running_ids=$(squeue -h -j "$array" -t RUNNING -o %i 2>/dev/null)
  if [ -n "$master" ] && [ "${array}_$master" != "$requeued" ]; then
    running_ids=$(echo "$running_ids" | grep -x "${array}_$master" || true)
  fi
  for id in $running_ids; do
    [ "$id" = "$requeued" ] && continue
    task=${id##*_}
    done_runs=$(completed_runs "$task")
    if [ "$done_runs" -gt 0 ] && [ "$done_runs" -lt 1000 ]; then
      scancel --batch --signal=TERM "$id"
      termed=$id
      echo "sent SIGTERM to $id after $done_runs of its 1200 runs (the array's own job id is task ${master:-?})"
      break 2
    fi
  done
  sleep 0.05
done
[ -n "$termed" ] || { echo "FAIL: never caught a second task running to stop with SIGTERM"; exit 1; }
# It requeues itself (sweep.sbatch): wait for its second start.
for _ in $(seq 1200); do
  scontrol show job "$termed" | grep -q 'Restarts=[1-9]' && break
  sleep 0.05
done
start_now "$termed"

# Wait for the array and the dependent summary job to finish.
for _ in $(seq 1200); do
  [ -z "$(squeue -h -j "$array,$summary" -o %i 2>/dev/null)" ] && break
  sleep 0.25
done
[ -z "$(squeue -h -j "$array,$summary" -o %i 2>/dev/null)" ] || { echo "FAIL: jobs still queued"; squeue; exit 1; }
for t in 0 1 2 3; do
  st=$(scontrol show job "${array}_$t" | grep -Eo 'JobState=[A-Z]+' | head -n 1)
  rs=$(scontrol show job "${array}_$t" | grep -Eo 'Restarts=[0-9]+' | head -n 1)
  echo "task $t: $st $rs"
  [ "$st" = "JobState=COMPLETED" ] || { echo "FAIL: task $t is $st"; exit 1; }
  # A self-requeue restarts only its own task, never its siblings.
  if [ "${array}_$t" != "$requeued" ] && [ "${array}_$t" != "$termed" ] && [ "$rs" != "Restarts=0" ]; then
    echo "FAIL: task $t restarted ($rs) though only ${requeued##*_} and ${termed##*_} were stopped"; exit 1
  fi
done
log_termed=$(ls "$work"/jobs/*_"${termed##*_}".out)
grep -q "terminate (SIGTERM)" "$log_termed" || { echo "FAIL: the stopped task's log does not show the SIGTERM"; exit 1; }
grep -q "stopped by a signal (exit 143)" "$log_termed" || { echo "FAIL: the stopped task did not exit 143 and requeue itself"; exit 1; }
for j in "$requeued" "$termed"; do
  scontrol show job "$j" | grep -q 'Restarts=[1-9]' || { echo "FAIL: $j shows no restart"; exit 1; }
  grep -q "already done" "$work"/jobs/*_"${j##*_}".out || { echo "FAIL: $j did not resume its shard"; exit 1; }
done
grep -q "restart 1" "$work"/jobs/*_"${requeued##*_}".out || { echo "FAIL: the requeued task's log shows no second start"; exit 1; }
grep -q "already done" "$work"/jobs/*_"${requeued##*_}".out || { echo "FAIL: the requeued task did not resume its shard"; exit 1; }
echo "array and summary finished in $(( $(date +%s) - start )) s"
st=$(scontrol show job "$summary" | grep -Eo 'JobState=[A-Z]+' | head -n 1)
[ "$st" = "JobState=COMPLETED" ] || { echo "FAIL: summary job is $st"; exit 1; }
test -s "$out/summary.md" || { echo "FAIL: no summary written"; exit 1; }

# The same sweep locally, unsharded; rows and summaries must match.
"$bin" run "$exp" --quiet --out "$work/local" > /dev/null
"$bin" check "$out"
python3 "$here/compare_rows.py" "$work/local" --vs "$out"
"$bin" summarize "$work/local" --format markdown --out "$work/local-summary.md"
cmp "$work/local-summary.md" "$out/summary.md" && echo "cluster summary equals the local summary"

# A shard deleted on purpose is reported missing.
rm -f "$out"/runs/part-s0003of0004-*.parquet "$out"/_manifest-s0003of0004.json
set +e
report=$("$bin" check "$out")
rc=$?
set -e
echo "$report"
[ "$rc" -eq 3 ] && echo "$report" | grep -q "missing shards (of 4): 3" || { echo "FAIL: check did not report shard 3 missing (exit $rc)"; exit 1; }
passed=1

# An adaptive sweep as a Slurm chain: a planning job per round submits that round's job array
# and, after it, the next planning job, until no round is needed; then it summarises. Rows and
# _adaptive.json must equal a local adaptive run.
expa="$work/adaptive.toml"
cat > "$expa" <<TOML
name = "slurm-adaptive"
seed = 99
horizon_s = 10.0
controllers = ["lyapunov", "dfl"]
[loop]
noise_scale = 1.0
hold_s = 0.01
[axes]
delay_s = { values = [0.0, 0.04, 0.08] }
[adaptive]
round_replicates = 48
max_replicates = 192
decide = { threshold = 0.2, confidence = 0.9 }
refine = { axis = "delay_s", tolerance = 0.02 }
TOML
outa="$work/adaptive-out"
starta=$(date +%s)
SKIDLAB="$bin" "$repo/experiments/slurm/submit.sh" --adaptive "$expa" "$outa" 3 --chdir="$work/jobs" --output="$work/jobs/%x-%A_%a.out"
for _ in $(seq 2400); do
  grep -q '^done' "$outa/_slurm_chain.log" 2>/dev/null && break
  sleep 0.25
done
cat "$outa/_slurm_chain.log" 2>/dev/null || true
grep -q '^done' "$outa/_slurm_chain.log" 2>/dev/null || { echo "FAIL: the adaptive chain did not finish"; squeue; exit 1; }
rounds=$(grep -c '^round' "$outa/_slurm_chain.log")
[ "$rounds" -ge 3 ] || { echo "FAIL: the chain ran $rounds rounds, expected at least 3"; exit 1; }
echo "adaptive chain: $rounds rounds in $(( $(date +%s) - starta )) s"
"$bin" run "$expa" --quiet --out "$work/adaptive-local" > /dev/null
python3 "$here/compare_rows.py" "$work/adaptive-local" --vs "$outa"
cmp "$work/adaptive-local/_adaptive.json" "$outa/_adaptive.json" || { echo "FAIL: the chain's _adaptive.json differs from the local run's"; exit 1; }
grep -q "Boundaries found by the search" "$outa/summary.md" || { echo "FAIL: the chain's summary lacks the boundary table"; exit 1; }
echo "adaptive Slurm chain equals the local adaptive run"
passed=$((passed + 1))

# A user's own law through the unchanged scripts: the example binary as SKIDLAB.
if [ -n "$example" ]; then
  exp3="$work/three.toml"
  cat > "$exp3" <<TOML
name = "slurm-three"
seed = 11
horizon_s = 10.0
controllers = ["lyapunov", "dfl", "kanayama"]
replicates = 40
[loop]
noise_scale = 1.0
[axes]
delay_s = { values = [0.0, 0.01] }
TOML
  out3="$work/three-out"
  submitted=$(SKIDLAB="$example" "$repo/experiments/slurm/submit.sh" "$exp3" "$out3" 2 --chdir="$work/jobs" --output="$work/jobs/%x-%A_%a.out")
  echo "$submitted"
  array3=$(echo "$submitted" | sed -E 's/^array job ([0-9]+).*/\1/')
  summary3=$(echo "$submitted" | sed -E 's/.*summary job ([0-9]+).*/\1/')
  for _ in $(seq 1200); do
    [ -z "$(squeue -h -j "$array3,$summary3" -o %i 2>/dev/null)" ] && break
    sleep 0.25
  done
  st=$(scontrol show job "$summary3" | grep -Eo 'JobState=[A-Z]+' | head -n 1)
  [ "$st" = "JobState=COMPLETED" ] || { echo "FAIL: the three-law summary job is $st"; exit 1; }
  "$example" run "$exp3" --quiet --out "$work/three-local" > /dev/null
  python3 "$here/compare_rows.py" "$work/three-local" --vs "$out3"
  grep -q kanayama "$out3/summary.md" || { echo "FAIL: the three-law summary lacks the third law"; exit 1; }
  echo "three-law array (the example binary) equals its local run"
  passed=$((passed + 1))
fi
echo "slurm cluster test: $passed passed, 0 failed"
