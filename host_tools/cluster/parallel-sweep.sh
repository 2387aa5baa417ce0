#!/bin/bash
# A sharded `retro sweep` across the hosts listed in a file, with GNU parallel: N shards, each
# `retro sweep --shard i/N`, handed to the hosts as they become free, then merged here.
#
#   host_tools/cluster/parallel-sweep.sh <hosts file> <N shards> <out_dir> [retro sweep options]
#
# The hosts file is GNU parallel's --sshloginfile: one host a line, "2/user@node1" to run 2 shards at
# once there, ":" for this machine (without ssh). Every host needs `retro` ($RETRO, default on PATH) and
# the output directory at the same path (a shared file system), since each shard writes its table there.
# A shard that fails is retried once (--retries 2) and resumes its own table (--resume); parallel exits
# non-zero when a shard still fails, and then nothing is merged.
set -euo pipefail
if [[ $# -lt 3 ]]; then
  echo "usage: parallel-sweep.sh <hosts file> <N shards> <out_dir> [retro sweep options]" >&2
  exit 1
fi
hosts=$1
n=$2
out_dir=$(mkdir -p "$3" && cd "$3" && pwd)
shift 3
retro=${RETRO:-retro}
quoted=$(printf '%q ' "$@")
seq 0 $((n - 1)) | parallel --will-cite --sshloginfile "$hosts" --retries 2 --halt now,fail=1 \
  --joblog "$out_dir/parallel.log" \
  "$(printf '%q' "$retro") sweep $quoted --shard {}/$n --resume -o $(printf '%q' "$out_dir")/shard-{}-of-$n.csv"
shards=()
for ((i = 0; i < n; ++i)); do shards+=("$out_dir/shard-$i-of-$n.csv"); done
"$retro" sweep merge "${shards[@]}" -o "$out_dir/sweep.csv"
