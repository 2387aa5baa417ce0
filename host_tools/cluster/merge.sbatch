#!/bin/bash
# The merge job of a sharded sweep: combines <out_dir>/shard-*-of-N.csv into <out_dir>/sweep.csv (rows in
# job order, regret across the shards). Submitted by submit-sweep.sh with --dependency=afterok on the
# array, so it runs only when every shard task succeeded.
#
#   sbatch --dependency=afterok:<array job id> host_tools/cluster/merge.sbatch out/kl 16
#SBATCH --job-name=retro-sweep-merge
#SBATCH --cpus-per-task=1
#SBATCH --output=retro-sweep-merge-%j.log
set -euo pipefail
if [[ $# -ne 2 ]]; then
  echo "usage: sbatch merge.sbatch <out_dir> <N shards>" >&2
  exit 1
fi
out_dir=$1
n=$2
shards=()
for ((i = 0; i < n; ++i)); do shards+=("$out_dir/shard-$i-of-$n.csv"); done
exec "${RETRO:-retro}" sweep merge "${shards[@]}" -o "$out_dir/sweep.csv"
