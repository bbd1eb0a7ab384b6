#!/bin/sh
# The report's five phenomena, read from --stats as a user of the program would: each backend
# runs the default theme headless, seeded, for PHENOMENA_SECONDS simulated seconds (one tiny
# frame per second, so the cost is the physics), and its CSV must show a cold pool at rest
# through the warm-up, then wax rising high as a column, splitting, blobs meeting other blobs
# without merging, wax coming back down and merging with the pool, with nothing outside the
# glass and nothing non-finite at any second. The pool's dome (its centre standing above its
# rim) must grow as the pool warms, before the first column.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
SECONDS_RUN=${PHENOMENA_SECONDS:-180}
lavalamp="$BUILD/lavalamp"
tmp=$(mktemp -d)
isolate_trap 'rm -rf "$tmp"'
height=$(sed -n 's/^ *height *= *\([0-9.]*\);.*/\1/p' themes/astro.cfg | head -n 1)
[ -n "$height" ] || { echo "FAIL: no bottle height in themes/astro.cfg"; exit 1; }
status=0
for backend in particles box2d mesh; do
    csv="$tmp/$backend.csv"
    if ! "$lavalamp" --headless --backend "$backend" --seed 1 --frames "$SECONDS_RUN" --rate 1 \
            --size 40x60 --stats "$csv" --output "$tmp/$backend.png" >"$tmp/out" 2>&1; then
        echo "FAIL: $backend: lavalamp exited with an error:"; sed 's/^/  /' "$tmp/out"
        status=1; continue
    fi
    # Columns: time,blobs,splits,merges,collisions,wax_centre_height,pool_fraction,
    #          highest_wax,mean_speed,mean_temperature,outside_glass,non_finite,pool_dome
    if ! awk -F, -v H="$height" -v name="$backend" -v want="$SECONDS_RUN" '
        NR == 1 { if ($1 != "time" || $13 != "pool_dome") { print "bad header: " $0; bad = 1 }; next }
        {
            rows++
            if ($11 != 0 || $12 != 0) { printf "t=%s: %s outside the glass, %s non-finite\n", $1, $11, $12; bad = 1 }
            if ($1 <= 5 && ($3 > 0 || $8 > 0.35 * H)) {
                printf "t=%s: still cold, yet %s splits and wax at %s cm of %s\n", $1, $3, $8, H; bad = 1
            }
            if (rows == 1) cold_dome = $13
            # The dome just before the first column: the last second with no split and all
            # the wax still low.
            if (!risen && $3 == 0 && $8 <= 0.25 * H) { warm_dome = $13; warm_time = $1 } else risen = 1
            if ($8 > top) { top = $8; top_time = $1 }
            # Down again: the highest wax, after a rise above 0.6 H, back below 0.4 H.
            if (top >= 0.6 * H && $8 <= 0.4 * H) came_down = 1
            if ($2 > most_blobs) most_blobs = $2
            splits = $3; merges = $4; collisions = $5
        }
        END {
            if (rows < want - 1) { printf "only %d seconds of statistics for %d\n", rows, want; bad = 1 }
            if (warm_dome < 0.3 || warm_dome < cold_dome + 0.2) {
                printf "the pool did not dome as it warmed: %.2f cm at t=1, %.2f cm at t=%s\n",
                       cold_dome, warm_dome, warm_time; bad = 1
            }
            if (top < 0.6 * H) { printf "the wax rose only to %.1f cm of %.1f\n", top, H; bad = 1 }
            if (splits < 3) { printf "%d splits: the column did not break up\n", splits; bad = 1 }
            if (collisions < 1 || most_blobs < 3) {
                printf "%d collisions, at most %d blobs at once: blobs did not meet without merging\n",
                       collisions, most_blobs; bad = 1
            }
            if (!came_down) { printf "the wax never came back down (highest %.1f cm at t=%s)\n", top, top_time; bad = 1 }
            if (merges < 2) { printf "%d merges: wax did not merge back into the pool\n", merges; bad = 1 }
            printf "%s: pool dome %.2f -> %.2f cm by t=%s; rose to %.1f cm of %.1f, %d splits, %d merges, %d collisions, up to %d blobs\n",
                   name, cold_dome, warm_dome, warm_time, top, H, splits, merges, collisions, most_blobs
            exit bad
        }' "$csv"; then
        echo "FAIL: $backend (statistics in $csv)"
        status=1
    fi
done
exit $status
