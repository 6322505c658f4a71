#!/usr/bin/env bash
# Bake a scene as an N-task Slurm job array, then merge the shards in a job
# that starts only when every array task has succeeded.
#
#   deploy/slurm/submit.sh SCENE N OUT [extra `ivg bake` arguments...]
#
# writes OUT/shards/shard-K-of-N.ivgshard (one per task, checkpoints beside
# them while running) and then OUT/grids/*.exr, the same files one
# `ivg bake SCENE -o OUT/grids` writes. SCENE and OUT must be on a file
# system every node sees. Set IVG to the command that runs ivg on a node
# (default: `ivg` on PATH; e.g. IVG="apptainer exec ivg.sif ivg"), and
# SBATCH_ARGS for site options (partition, account, time), e.g.
#   SBATCH_ARGS="--partition=cpu --time=02:00:00" deploy/slurm/submit.sh room.toml 16 /scratch/room
# A requeued or preempted task appends to its log (--open-mode=append), so
# the log keeps what the stopped run kept. Progress: `ivg merge --status OUT/shards`. A task that failed for good
# leaves the merge job pending (DependencyNeverSatisfied): cancel it, rerun
# that index (sbatch --array=K deploy/slurm/bake-shard.sbatch SCENE N OUT/shards)
# and then the merge (sbatch deploy/slurm/merge.sbatch OUT/shards OUT/grids).
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
# shellcheck source=args.sh # (as check.sh runs it, from deploy/)
. "$here/../args.sh"
need_args 3 "$0 SCENE N OUT [ivg bake arguments...]" "$@"
scene=$1
n=$2
out=$3
shift 3
shard_count "$n"
mkdir -p "$out/shards" "$out/logs"
read -r -a site <<< "${SBATCH_ARGS:-}"

array=$(sbatch --parsable "${site[@]}" \
    --job-name=ivg-bake --array="1-$n" --requeue --open-mode=append \
    --output="$out/logs/bake-%A_%a.log" \
    "$here/bake-shard.sbatch" "$scene" "$n" "$out/shards" "$@")
array=${array%%;*}
merge=$(sbatch --parsable "${site[@]}" \
    --job-name=ivg-merge --dependency="afterok:$array" \
    --output="$out/logs/merge-%j.log" \
    "$here/merge.sbatch" "$out/shards" "$out/grids")
echo "bake array job $array ($n tasks), merge job ${merge%%;*}"
echo "progress: ${IVG:-ivg} merge --status $out/shards"
