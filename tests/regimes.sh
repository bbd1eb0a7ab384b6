#!/bin/sh
# The lamp's three regimes, read from --stats as a user of the program would: the default theme
# (particles at its default level, seed 1) in a cold room, in the theme's own and in a hot one
# (--set room_temperature), REGIMES_SECONDS simulated seconds each (one tiny frame a second).
# From 120 s on, each run is classified by what a person sees (docs/PHENOMENA.md, "Regimes"):
#   hot    the pool holds under half the wax in more than half the seconds: the wax stays up
#   cold   the wax reaches above 0.6 of the glass's height in under a quarter of the seconds,
#          and the pool holds over 0.85 of it on average: a lump, thin columns that fall back
#   right  anything else: a pool that sends wax up and takes it back
# The cold room must read cold, the theme's room right and the hot room hot.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
SECONDS_RUN=${REGIMES_SECONDS:-400}
lavalamp="$BUILD/lavalamp"
tmp=$(mktemp -d)
isolate_trap 'rm -rf "$tmp"'
height=$(sed -n 's/^ *height *= *\([0-9.]*\);.*/\1/p' themes/astro.cfg | head -n 1)
[ -n "$height" ] || { echo "FAIL: no bottle height in themes/astro.cfg"; exit 1; }
status=0
for case in "10 cold" "0 right" "32 hot"; do
    set -- $case
    room=$1 want=$2
    csv="$tmp/room-$room.csv"
    if ! "$lavalamp" --headless --seed 1 --frames "$SECONDS_RUN" --rate 1 --size 40x60 \
            --set room_temperature="$room" --stats "$csv" --output "$tmp/room-$room.png" \
            >"$tmp/out" 2>&1; then
        echo "FAIL: room_temperature=$room: lavalamp exited with an error:"
        sed 's/^/  /' "$tmp/out"
        status=1; continue
    fi
    # Columns: time,blobs,splits,merges,collisions,wax_centre_height,pool_fraction,highest_wax,...
    got=$(awk -F, -v H="$height" '
        NR > 1 && $1 >= 120 {
            n++; pool += $7; blobs += $2; centre += $6
            if ($7 < 0.5) lifted++
            if ($8 > 0.6 * H) high++
        }
        END {
            if (n == 0) { print "none"; exit }
            regime = lifted > 0.5 * n ? "hot" : (high < 0.25 * n && pool > 0.85 * n) ? "cold" : "right"
            printf "%s (pool %.2f of the wax, under half in %.0f%% of the seconds; wax above 0.6 of the glass %.0f%%; %.1f blobs; centre %.1f cm)\n",
                   regime, pool / n, 100 * lifted / n, 100 * high / n, blobs / n, centre / n
        }' "$csv")
    label=$([ "$room" = 0 ] && echo "the theme's room" || echo "a room at $room C")
    echo "$label: $got"
    case $got in
        "$want "*) ;;
        *) echo "FAIL: $label should be $want"; status=1 ;;
    esac
done
exit $status
