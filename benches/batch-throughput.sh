#!/bin/sh
# Batch throughput: 64 frames of 160x120 (scenes/animation/orbit.toml) in one process, on one
# thread and on every core, alternated ROUNDS times; prints the best images/s of each and their
# ratio. Best-of-N, because a shared machine only ever slows a run down.
#   usage: benches/batch-throughput.sh [raypack binary] [rounds]
set -eu
raypack=${1:-target/release/raypack}
rounds=${2:-10}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
images_per_second() {
    rm -f "$out"/*.png
    "$raypack" render scenes/animation/orbit.toml -o "$out/{frame:04}.png" --threads "$1" 2>&1 |
        sed -n 's/.*(\([0-9.]*\) images\/s.*/\1/p'
}
i=0
while [ "$i" -lt "$rounds" ]; do
    images_per_second 1 >>"$out/one"
    images_per_second 0 >>"$out/all"
    i=$((i + 1))
done
one=$(sort -g "$out/one" | tail -n 1)
all=$(sort -g "$out/all" | tail -n 1)
echo "1 thread: $one images/s; all $(nproc) cores: $all images/s; ratio $(echo "$all / $one" | bc -l | cut -c1-4)"
