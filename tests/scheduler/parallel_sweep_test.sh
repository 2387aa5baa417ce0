#!/bin/bash
# parallel_sweep_test.sh <retro binary> <source dir>: a sharded `retro sweep` through GNU parallel with a
# hosts file (host_tools/cluster/parallel-sweep.sh). The hosts file lists this machine as ":" (GNU
# parallel runs those jobs without ssh), so the test needs no ssh server; a file of real hosts works the
# same way. The merged table must equal a one-machine run (the compute-time columns aside).
set -euo pipefail
retro=$(readlink -f "$1")
src=$(readlink -f "$2")
command -v parallel >/dev/null || { echo "needs GNU parallel (Debian parallel)"; exit 1; }
T=$(mktemp -d /tmp/retro-parallel.XXXXXX)
trap 'rm -rf "$T"' EXIT
sweep_args=(--throws 2 --seed 9 --methods oracle,warm_start_mpc)
printf '1/:\n' >"$T/hosts"
RETRO="$retro" nice -n 10 "$src/host_tools/cluster/parallel-sweep.sh" "$T/hosts" 3 "$T/out" "${sweep_args[@]}"
nice -n 10 "$retro" sweep "${sweep_args[@]}" -o "$T/one.csv" >/dev/null
"$src/tests/scheduler/compare_tables.sh" "$T/out/sweep.csv" "$T/one.csv"
[[ $(wc -l <"$T/out/parallel.log") -eq 4 ]]  # the job log: a header and one line per shard
echo "parallel: merged table of 3 shards equals the one-machine table"
