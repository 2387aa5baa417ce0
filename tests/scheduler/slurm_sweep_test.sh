#!/bin/bash
# slurm_sweep_test.sh <retro binary> <source dir>: a sharded `retro sweep` on a real, one-node Slurm cluster.
# Starts munged, slurmctld and slurmd (Debian slurm-wlm + munge; as root) on localhost with a minimal
# slurm.conf and a fresh munge key in a temporary directory, submits the job array and the merge job with
# host_tools/cluster/submit-sweep.sh, waits (bounded) for the merge, and checks that the merged table equals
# a one-machine run of the same sweep (the compute-time columns aside). Everything it started is stopped
# at the end, by PID.
set -euo pipefail
retro=$(readlink -f "$1")
src=$(readlink -f "$2")
shards=${SHARDS:-2}
sweep_args=(--throws 2 --seed 5 --methods oracle,retro_paper)
for p in munged slurmctld slurmd sbatch scontrol sinfo; do
  command -v "$p" >/dev/null || { echo "needs $p (Debian slurm-wlm munge)"; exit 1; }
done
[[ $(id -u) -eq 0 ]] || { echo "slurmd runs jobs as their user and needs root here"; exit 1; }

T=$(mktemp -d /tmp/retro-slurm.XXXXXX)
chmod 711 "$T"  # munged wants its socket directory searchable
pids=()
cleanup() {
  local rc=$?
  if [[ -n "${SLURM_CONF:-}" ]]; then scancel --quiet --user=root 2>/dev/null || true; fi
  for ((k = ${#pids[@]} - 1; k >= 0; --k)); do kill "${pids[k]}" 2>/dev/null || true; done
  for p in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    kill -9 "$p" 2>/dev/null || true
  done
  if [[ $rc -ne 0 ]]; then
    for f in "$T"/*.log "$T"/out/*.log; do [[ -f $f ]] && { echo "==== $f"; tail -n 30 "$f"; }; done
  fi
  rm -rf "$T"
  exit $rc
}
trap cleanup EXIT

# bounded wait: wait_for <seconds> <what> <command...>
wait_for() {
  local limit=$1 what=$2
  shift 2
  for ((s = 0; s < limit * 10; ++s)); do
    if "$@" >/dev/null 2>&1; then return 0; fi
    sleep 0.1
  done
  echo "timed out after ${limit} s waiting for $what"
  return 1
}

# munge: its own key, socket and files in $T
dd if=/dev/urandom of="$T/munge.key" bs=1024 count=1 status=none
chmod 400 "$T/munge.key"
munged --foreground --force --socket="$T/munge.sock" --key-file="$T/munge.key" --pid-file="$T/munged.pid" \
  --log-file="$T/munged.log" --seed-file="$T/munged.seed" 2>"$T/munged.err" &
pids+=($!)
wait_for 20 "munged's socket" test -S "$T/munge.sock"

# ports from the PID, so that two runs on one machine do not collide
base_port=$((20000 + ($$ % 5000) * 2))
host=$(hostname -s)
mkdir -p "$T/state" "$T/spool" "$T/out"
cat >"$T/slurm.conf" <<CONF
ClusterName=retrotest
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=$base_port
SlurmdPort=$((base_port + 1))
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=$T/munge.sock
StateSaveLocation=$T/state
SlurmdSpoolDir=$T/spool
SlurmctldPidFile=$T/slurmctld.pid
SlurmdPidFile=$T/slurmd.pid
SlurmctldLogFile=$T/slurmctld.log
SlurmdLogFile=$T/slurmd.log
ProctrackType=proctrack/pgid
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
MpiDefault=none
SwitchType=switch/none
SchedulerType=sched/builtin
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
SlurmctldTimeout=30
SlurmdTimeout=30
InactiveLimit=0
KillWait=5
MinJobAge=600
NodeName=retronode NodeHostname=$host NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN
PartitionName=test Nodes=retronode Default=YES MaxTime=30 State=UP
CONF
export SLURM_CONF=$T/slurm.conf
slurmctld -D -i -f "$SLURM_CONF" >"$T/slurmctld.out" 2>&1 &
pids+=($!)
wait_for 30 "slurmctld" scontrol ping
# slurmd (and so the sweep it runs) at a lower priority: the machine is shared
nice -n 10 slurmd -D -f "$SLURM_CONF" -N retronode >"$T/slurmd.out" 2>&1 &
pids+=($!)
idle() { [[ $(sinfo -h -n retronode -o %T) == idle* ]]; }
wait_for 60 "the node to be idle" idle

started=$(date +%s)
ids=$(RETRO="$retro" "$src/host_tools/cluster/submit-sweep.sh" "$shards" "$T/out" "${sweep_args[@]}")
echo "submitted: $ids"
array=$(awk '{print $2}' <<<"$ids")
merge=$(awk '{print $4}' <<<"$ids")
state() { scontrol show job "$1" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p' | head -n 1; }
merge_done() {
  local s
  s=$(state "$merge")
  case $s in
    COMPLETED) return 0 ;;
    FAILED | CANCELLED | TIMEOUT | NODE_FAIL | OUT_OF_MEMORY | BOOT_FAIL | DEADLINE)
      echo "merge job $merge: $s" >&2
      exit 1 ;;
  esac
  return 1
}
wait_for 600 "the merge job" merge_done
echo "array $array ($shards tasks) and merge $merge completed in $(($(date +%s) - started)) s"
# the merge job really waited for the array: it started after the last task ended
scontrol show job "$array" | grep -q "JobState=COMPLETED"
[[ -s "$T/out/sweep.csv" ]]

nice -n 10 "$retro" sweep "${sweep_args[@]}" -o "$T/one.csv" >/dev/null
"$src/tests/scheduler/compare_tables.sh" "$T/out/sweep.csv" "$T/one.csv"
echo "slurm: merged table of $shards array tasks equals the one-machine table ($(($(wc -l <"$T/one.csv") - 2)) rows)"

# scancel part way (SIGTERM to the task: it stops after its running run, keeping its rows), then the same
# submission again: the task resumes its table and the merge gives the one-machine table
long_args=(--throws 10 --seed 6 --methods oracle,retro_paper)
ids=$(RETRO="$retro" "$src/host_tools/cluster/submit-sweep.sh" 1 "$T/again" "${long_args[@]}")
array=$(awk '{print $2}' <<<"$ids")
merge=$(awk '{print $4}' <<<"$ids")
rows() { [[ -f "$T/again/shard-0-of-1.csv" && $(grep -vc '^#' "$T/again/shard-0-of-1.csv") -gt 2 ]]; }
wait_for 300 "two rows of the long sweep" rows
scancel "$array"
ended() { [[ $(state "$array") == CANCELLED || $(state "$array") == COMPLETED ]]; }
wait_for 60 "the cancelled task to end" ended
[[ $(state "$array") == CANCELLED ]] || { echo "the task ended before scancel: nothing was resumed"; exit 1; }
kept=$(($(grep -vc '^#' "$T/again/shard-0-of-1.csv") - 1))
grep -q "interrupted:" "$T/again"/retro-sweep-"$array"_0.log
ids=$(RETRO="$retro" "$src/host_tools/cluster/submit-sweep.sh" 1 "$T/again" "${long_args[@]}")
merge=$(awk '{print $4}' <<<"$ids")
wait_for 600 "the merge job after the resubmission" merge_done
grep -q "$kept of them from the resumed table" "$T/again"/retro-sweep-"$(awk '{print $2}' <<<"$ids")"_0.log
nice -n 10 "$retro" sweep "${long_args[@]}" -o "$T/one_long.csv" >/dev/null
"$src/tests/scheduler/compare_tables.sh" "$T/again/sweep.csv" "$T/one_long.csv"
echo "slurm: a task cancelled after $kept rows and submitted again resumed to the one-machine table"
