#!/usr/bin/env bash
# Measures what sharding costs on one machine: one plain bake of SCENE
# against its N shards run one after another, then the merge; checks that
# the merged grid files equal the plain bake's byte for byte, and projects
# the wall time on N nodes (the slowest shard plus the merge).
#
#   deploy/bench-shards.sh SCENE N [ivg bake arguments...]
#   e.g. deploy/bench-shards.sh assets/scenes/lucy-room.toml 4 --samples 1024
#
# IVG names the binary (default target/release/ivg); OUT the scratch folder
# (default out/bench-shards, emptied first).
set -euo pipefail

# shellcheck source=args.sh
. "$(dirname "${BASH_SOURCE[0]}")/args.sh"
need_args 2 "$0 SCENE N [ivg bake arguments...]" "$@"
scene=$1
n=$2
shift 2
shard_count "$n"
read -r -a ivg <<< "${IVG:-target/release/ivg}"
out=${OUT:-out/bench-shards}
rm -rf "$out"
mkdir -p "$out"

now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", b - a }'; }

t0=$(now)
"${ivg[@]}" bake "$scene" -o "$out/plain" "$@" > "$out/plain.log"
t1=$(now)
plain=$(elapsed "$t0" "$t1")
echo "plain bake: $plain s"

total=0
slowest=0
for k in $(seq 1 "$n"); do
    a=$(now)
    "${ivg[@]}" bake "$scene" --shard "$k/$n" -o "$out/shards" "$@" > "$out/shard-$k.log"
    b=$(now)
    s=$(elapsed "$a" "$b")
    echo "shard $k/$n: $s s"
    total=$(awk -v t="$total" -v s="$s" 'BEGIN { print t + s }')
    slowest=$(awk -v m="$slowest" -v s="$s" 'BEGIN { print (s > m ? s : m) }')
done

a=$(now)
"${ivg[@]}" merge "$out/shards" -o "$out/merged" > "$out/merge.log"
b=$(now)
merge=$(elapsed "$a" "$b")

for f in "$out"/plain/*.exr; do
    cmp "$f" "$out/merged/$(basename "$f")"
done
echo "merged grid files equal the plain bake's byte for byte ($(find "$out/plain" -name '*.exr' | wc -l) files)"
awk -v p="$plain" -v t="$total" -v m="$merge" -v w="$slowest" -v n="$n" 'BEGIN {
    printf "shards one after another: %.2f s (%.2fx the plain bake; overhead %.2f s)\n", t, t / p, t - p
    printf "merge: %.2f s\n", m
    printf "projected wall time on %d nodes like this one: %.2f s (slowest shard + merge), %.2fx faster than one\n", n, w + m, p / (w + m)
}'
