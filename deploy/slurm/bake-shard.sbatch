#!/usr/bin/env bash
# One array task of a sharded bake (submitted by submit.sh):
#   sbatch --array=1-N bake-shard.sbatch SCENE N SHARD_DIR [ivg bake arguments...]
# `--shard auto/N` takes K from SLURM_ARRAY_TASK_ID; `--resume` makes a
# requeued or preempted task continue from its checkpoint (and a task whose
# shard file is already written do nothing).
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=16
#SBATCH --requeue
set -euo pipefail

if [[ $# -lt 3 ]]; then
    echo "usage: sbatch --array=1-N $0 SCENE N SHARD_DIR [ivg bake arguments...]" >&2
    exit 2
fi
scene=$1
n=$2
shards=$3
shift 3
read -r -a ivg <<< "${IVG:-ivg}"
threads=${SLURM_CPUS_PER_TASK:-$(nproc)}
exec "${ivg[@]}" bake "$scene" --shard "auto/$n" -o "$shards" --resume \
    --threads "$threads" "$@"
