#!/usr/bin/env bash
# Argument checks shared by the deploy scripts that take `SCENE N ...`
# (bench-shards.sh, slurm/submit.sh); sourced, not run.

# need_args COUNT USAGE "$@": exits 2 with "usage: USAGE" unless at least
# COUNT arguments follow.
need_args() {
    local count=$1 usage=$2
    shift 2
    if [[ $# -lt $count ]]; then
        echo "usage: $usage" >&2
        exit 2
    fi
}

# shard_count N: exits 2 unless N is a positive whole number.
shard_count() {
    if ! [[ $1 =~ ^[1-9][0-9]*$ ]]; then
        echo "N must be a positive whole number, not '$1'" >&2
        exit 2
    fi
}
