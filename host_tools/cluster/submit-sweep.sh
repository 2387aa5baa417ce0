#!/bin/bash
# Submits a sharded `retro sweep` to Slurm: a job array of N shard tasks (sweep.sbatch) and a merge job
# (merge.sbatch) that depends on the whole array (afterok). Prints the two job ids.
#
#   host_tools/cluster/submit-sweep.sh <N shards> <out_dir> [retro sweep options]
#   host_tools/cluster/submit-sweep.sh 16 out/kl --throws 1000 --kl-threshold 0.1,0.5,2
#
# Extra sbatch options go in $SBATCH_OPTS (e.g. "--partition=cpu --cpus-per-task=2 --time=02:00:00").
# The scripts and $RETRO must be reachable from every node (a shared file system); the output directory
# too, since the merge job reads every shard.
set -euo pipefail
if [[ $# -lt 2 ]]; then
  echo "usage: submit-sweep.sh <N shards> <out_dir> [retro sweep options]" >&2
  exit 1
fi
n=$1
out_dir=$2
shift 2
here=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$out_dir"
# shellcheck disable=SC2086  # SBATCH_OPTS is a list of options
array=$(sbatch --parsable ${SBATCH_OPTS:-} --array="0-$((n - 1))" --chdir="$out_dir" "$here/sweep.sbatch" \
        "$(cd "$out_dir" && pwd)" "$@")
array=${array%%;*}
# shellcheck disable=SC2086
merge=$(sbatch --parsable ${SBATCH_OPTS:-} --dependency="afterok:$array" --kill-on-invalid-dep=yes \
        --chdir="$out_dir" "$here/merge.sbatch" "$(cd "$out_dir" && pwd)" "$n")
merge=${merge%%;*}
echo "array $array merge $merge"
