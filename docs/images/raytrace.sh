#!/bin/sh
# Renders docs/images/raytrace-THEME.png: every shipped theme ray traced at the moment of the
# looks' pictures (its own backend, seed 1, 90 simulated seconds, 200x300, 256 samples a
# pixel), and docs/images/raytrace-seq-N.png: the default lamp ray traced every simulated
# second from 20 to 27 s (200x300, 64 samples), and raytrace-seq.png, those as an animated
# PNG (with apngasm), with the lavalamp in BUILD (default build).
# Run from the top of the tree after `make` (about six minutes on two cores):
#   sh docs/images/raytrace.sh [BUILD]
set -eu
BUILD=${1:-build}
lavalamp="$BUILD/lavalamp"
out=docs/images
for theme in themes/*.cfg; do
    name=$(basename "$theme" .cfg)
    "$lavalamp" --headless --theme "$name" --look raytrace --samples 256 --seed 1 --frames 360 \
        --rate 4 --size 200x300 --output "$out/raytrace-$name.png" >/dev/null 2>&1
    echo "raytrace-$name.png"
done
# A frame a simulated second, frames 1 to 8 from 20 s on: the first 19 frames, one a
# second, are written and then replaced by the ones asked for.
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$lavalamp" --headless --look raytrace --samples 64 --seed 1 --frames 27 --rate 1 \
    --size 200x300 --output "$tmp/f-%d.png" >/dev/null 2>&1
for f in 20 21 22 23 24 25 26 27; do
    cp "$tmp/f-$f.png" "$out/raytrace-seq-$((f - 19)).png"
done
echo "raytrace-seq-{1..8}.png"
# And as one animated PNG, a simulated second a quarter of a second, where Debian's apngasm
# is installed (it only writes the file: nothing needs it to show one).
if command -v apngasm >/dev/null 2>&1; then
    apngasm "$out/raytrace-seq.png" $(for n in 1 2 3 4 5 6 7 8; do echo "$out/raytrace-seq-$n.png"; done) \
        1 4 -z1 >/dev/null
    echo "raytrace-seq.png"
fi
