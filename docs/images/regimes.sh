#!/bin/sh
# Renders docs/images/regime-cold.png, regime-right.png and regime-hot.png (the default theme,
# particles, seed 1, 300 simulated seconds in a room at 10, 21 and 32 C) and warmup-1..5.png
# (the same lamp at 21 C switched on cold, at 5, 20, 35, 50 and 70 s). Run from the top of
# the tree after `make`:
#   sh docs/images/regimes.sh
set -eu
BUILD=${BUILD:-build}
lavalamp="$BUILD/lavalamp"
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run="$lavalamp --headless --backend particles --seed 1 --rate 4 --size 400x600"
for case in "10 cold" "21 right" "32 hot"; do
    set -- $case
    $run --set room_temperature="$1" --frames 1200 --output "$tmp/room.png" >/dev/null
    cp "$tmp/room.png" "$out/regime-$2.png"
    echo "regime-$2.png: a room at $1 C, 300 s"
done
n=1
for t in 5 20 35 50 70; do
    $run --start cold --frames $((t * 4)) --output "$tmp/warm.png" >/dev/null
    cp "$tmp/warm.png" "$out/warmup-$n.png"
    echo "warmup-$n.png: switched on cold, $t s"
    n=$((n + 1))
done
