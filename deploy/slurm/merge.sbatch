#!/usr/bin/env bash
# The merge after every array task of a sharded bake succeeded (submitted by
# submit.sh with --dependency=afterok:ARRAY_JOB):
#   sbatch merge.sbatch SHARD_DIR GRID_DIR
#SBATCH --nodes=1
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
set -euo pipefail

if [[ $# -ne 2 ]]; then
    echo "usage: sbatch $0 SHARD_DIR GRID_DIR" >&2
    exit 2
fi
read -r -a ivg <<< "${IVG:-ivg}"
"${ivg[@]}" merge --status "$1"
exec "${ivg[@]}" merge "$1" -o "$2"
