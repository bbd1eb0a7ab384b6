#!/bin/sh
# Renders docs/images/backend-NAME-T.png: the default lamp (astro, seed 1, the lit look a
# headless run gets) with each backend at the same simulated moments T (seconds), with the
# lavalamp in BUILD (default build). Run from the top of the tree after `make`:
#   sh docs/images/backends.sh [BUILD]
set -eu
BUILD=${1:-build}
lavalamp="$BUILD/lavalamp"
out=docs/images
for backend in particles box2d mesh; do
    for t in 20 45 90 150; do
        "$lavalamp" --headless --backend "$backend" --seed 1 --frames $((t * 4)) --rate 4 \
            --size 300x450 --output "$out/backend-$backend-$t.png" >/dev/null
    done
    echo "backend-$backend-{20,45,90,150}.png"
done
