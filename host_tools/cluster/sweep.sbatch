#!/bin/bash
# One shard of a `retro sweep` as a Slurm job-array task: task i of an array of N runs `--shard i/N`
# into <out_dir>/shard-i-of-N.csv. Submit it with submit-sweep.sh (which adds the merge job), or by hand:
#
#   sbatch --array=0-15 --cpus-per-task=2 host_tools/cluster/sweep.sbatch out/kl --throws 1000 --kl-threshold 0.1,0.5,2
#
# Arguments: the output directory, then the `retro sweep` options of the whole sweep (the same for every
# task; not -o, --shard or --jobs, which this script sets). The table is appended as runs end and the task
# runs with --resume, so a task that Slurm requeues (node failure, preemption: `--requeue`) or that is
# resubmitted keeps the rows it had and runs only the rest. SIGTERM (scancel, the time limit) stops the
# task after its running runs; their rows are kept. `retro` is taken from $RETRO (default: on PATH).
#SBATCH --job-name=retro-sweep
#SBATCH --cpus-per-task=1
#SBATCH --output=retro-sweep-%A_%a.log
set -euo pipefail
if [[ $# -lt 1 ]]; then
  echo "usage: sbatch --array=0-<N-1> sweep.sbatch <out_dir> [retro sweep options]" >&2
  exit 1
fi
out_dir=$1
shift
: "${SLURM_ARRAY_TASK_ID:?run as a job array: sbatch --array=0-<N-1> ...}"
# the number of tasks: the array's size (array 0-(N-1), so max + 1 also when tasks are throttled with %)
n=$((SLURM_ARRAY_TASK_MAX + 1))
i=$SLURM_ARRAY_TASK_ID
mkdir -p "$out_dir"
exec "${RETRO:-retro}" sweep "$@" --jobs "${SLURM_CPUS_PER_TASK:-1}" --shard "$i/$n" --resume --progress \
  -o "$out_dir/shard-$i-of-$n.csv"
