#!/bin/sh
# Renders docs/images/phenomenon-*.png, the report's five phenomena on the default theme
# (particles backend, seed 1), at times read from the run's own --stats: the domed pool just
# before the first column, the column, the first split, the first blob-blob collision, and
# wax sinking back into the pool. Run from the top of the tree after `make`:
#   sh docs/images/phenomena.sh
set -eu
BUILD=${BUILD:-build}
lavalamp="$BUILD/lavalamp"
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run="$lavalamp --headless --backend particles --seed 1"
$run --frames 90 --rate 1 --size 40x60 --stats "$tmp/stats.csv" --output "$tmp/x.png" >/dev/null
# One time per phenomenon (seconds), from the statistics (a row a simulated second).
times=$(awk -F, 'NR > 1 {
    t = $1; splits = $3; merges = $4; collisions = $5; top = $8
    if (!t_rise && top <= 7) t_dome = t                       # warm pool, no column yet
    if (!t_rise && top > 10) t_rise = t                       # the column is climbing
    if (t_rise && !t_split && splits > 0 && t > t_rise) t_split = t
    if (!t_collide && collisions > 0) t_collide = t
    if (t_split && !t_peak && top < prev_top) t_peak = t      # the top wax turns back down
    if (t_peak && !t_sink && merges > 0 && t > t_peak) t_sink = t
    prev_top = top
} END { printf "%d %d %d %d %d\n", t_dome, t_rise, t_split, t_collide, t_sink }' "$tmp/stats.csv")
set -- $times
n=1
for t in "$@"; do
    case $n in
        1) what="domed pool";; 2) what="column";; 3) what="split";; 4) what="collision";; 5) what="sinking";;
    esac
    $run --frames $((t * 4)) --rate 4 --size 400x600 --output "$tmp/full.png" >/dev/null
    cp "$tmp/full.png" "$out/phenomenon-$n.png"
    echo "phenomenon-$n.png: $what at t = $t s"
    n=$((n + 1))
done
