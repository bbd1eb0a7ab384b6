#!/bin/sh
# Renders docs/images/look-THEME-LOOK.png: every shipped theme at the same seeded moment (its
# own backend, seed 1, 90 simulated seconds) in each look, with the lavalamp in BUILD
# (default build). Run from the top of the tree after `make`:
#   sh docs/images/looks.sh [BUILD]
set -eu
BUILD=${1:-build}
lavalamp="$BUILD/lavalamp"
out=docs/images
for theme in themes/*.cfg; do
    name=$(basename "$theme" .cfg)
    for look in plain lit full; do
        "$lavalamp" --headless --theme "$name" --look "$look" --seed 1 --frames 360 --rate 4 \
            --size 200x300 --output "$out/look-$name-$look.png" >/dev/null
    done
    echo "look-$name-{plain,lit,full}.png"
done
