#!/bin/sh
# Renders docs/images/wax-NAME-*.png: the default lamp (particles backend, seed 1) at five
# moments (the swelling pool, the rising column, its neck parting, blobs in contact, wax
# sinking back), with the lavalamp in BUILD (default build). Run from the top of the tree after `make`:
#   sh docs/images/wax.sh [BUILD] [NAME]      (NAME default "after")
# The "before" pictures of docs/PHENOMENA.md came from the tree before the wax surface kept
# its volume, built in another directory and passed as BUILD with NAME "before".
set -eu
BUILD=${1:-build}
name=${2:-after}
lavalamp="$BUILD/lavalamp"
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run="$lavalamp --headless --backend particles --seed 1"
# Seed 1's own --stats: the pool swells until 12 s, its first column parts at 13 s, the first
# contact between blobs is at 14 s and 16 s has four, and by 22 s the wax sinks back.
n=1
for frames in 44 50 53 64 88; do   # 4 frames a second: 11, 12.5, 13.25, 16, 22 s
    $run --frames $frames --rate 4 --size 400x600 --output "$tmp/full.png" >/dev/null
    cp "$tmp/full.png" "$out/wax-$name-$n.png"
    echo "wax-$name-$n.png at t = $((frames / 4)) s"
    n=$((n + 1))
done
