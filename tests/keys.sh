# The diagnostic keys in a window under a private Xvfb, judged from screenshots with the lamp
# paused (P), so only the key changes the picture: G draws the surface grid over the wax and
# takes it away again; R shows the diagnostic view with its legend in the top-left corner; S
# changes the surface cell and says so there for a moment. Paused, the lamp uses next to no
# CPU, and is drawn again when a window that covered it goes.
. tests/lib/xtest.sh
start_xvfb
"$lavalamp" --window --geometry 300x450 --seed 1 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
mapped() { xwininfo -name lavalamp 2>/dev/null | grep -q "IsViewable"; }
poll 20 mapped || fail "no lavalamp window"
win=$(xwininfo -name lavalamp | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
sleep 2                                  # the pool is drawn
"$xtool" key "$win" p || fail "xtool key p"
sleep 1
# snap NAME: a screenshot once two in a row agree (the paused lamp has settled on screen).
snap() {
    "$xtool" snap "$win" "$tmp/$1.png" || fail "xtool snap"
    i=0
    while :; do
        sleep 0.3
        "$xtool" snap "$win" "$tmp/$1.again.png" || fail "xtool snap"
        [ "$("$xtool" diff "$tmp/$1.png" "$tmp/$1.again.png" 0)" = 0 ] && break
        mv "$tmp/$1.again.png" "$tmp/$1.png"
        i=$((i + 1)); [ $i -gt 20 ] && fail "the paused window keeps changing"
    done
}
changed() { "$xtool" diff "$tmp/$1.png" "$tmp/$2.png" 24; }
snap plain
# Paused, the lamp draws nothing until something in it changes: over 2 s it uses next to no
# CPU (its clock ticks in /proc; a frame of this window costs about 10 ms, 30 of them 30%).
ticks() { awk '{ print $14 + $15 }' "/proc/$lamp/stat"; }
t0=$(ticks); sleep 2; used=$(( $(ticks) - t0 ))
tick=$(getconf CLK_TCK)
[ $(( used * 100 )) -lt $(( 3 * 2 * tick )) ] ||
    fail "paused, the lamp used $used ticks of $(( 2 * tick )) in 2 s (3% allowed)"
echo "paused: $used CPU ticks of $(( 2 * tick )) in 2 s"
# ... and is drawn again when uncovered.
"$xtool" create 300x450 cover >"$tmp/cover.id" &
cover=$!; pids="$pids $cover"
sleep 1
kill "$cover"; wait "$cover" 2>/dev/null
sleep 0.5; snap uncovered
n=$(changed plain uncovered)
[ "$n" -lt 20 ] || fail "uncovered, the paused lamp was not drawn again ($n pixels differ)"
"$xtool" key "$win" g || fail "xtool key g"
sleep 0.5; snap grid
n=$(changed plain grid)
[ "$n" -gt 300 ] || fail "G changed only $n pixels: no grid drawn"
"$xtool" key "$win" g || fail "xtool key g"
sleep 0.5; snap plain2
n=$(changed plain plain2)
[ "$n" -lt 20 ] || fail "a second G left $n pixels changed"
"$xtool" key "$win" r || fail "xtool key r"
sleep 0.5; snap diag
n=$(changed plain diag)
[ "$n" -gt 300 ] || fail "R changed only $n pixels: no diagnostic view"
# corner_changed A B: how many of 2800 samples of the top-left corner (where the text goes,
# above the lamp) differ between two screenshots.
corner() {
    coords=""
    for y in $(seq 2 2 40); do
        for x in $(seq 2 2 280); do coords="$coords $x $y"; done
    done
    # shellcheck disable=SC2086
    "$xtool" pixels "$tmp/$1.png" $coords
}
corner_changed() {
    corner "$1" >"$tmp/$1.corner"; corner "$2" >"$tmp/$2.corner"
    paste "$tmp/$1.corner" "$tmp/$2.corner" | awk '$1 != $2' | wc -l
}
n=$(corner_changed plain diag)
[ "$n" -gt 20 ] || fail "the R view has no legend ($n of 2800 corner samples changed)"
"$xtool" key "$win" r || fail "xtool key r"
sleep 0.5; snap plain3
"$xtool" key "$win" s || fail "xtool key s"
sleep 0.5; snap coarser
n=$(corner_changed plain3 coarser)
[ "$n" -gt 20 ] || fail "S said nothing on screen ($n of 2800 corner samples changed)"
sleep 3; snap later
n=$(corner_changed plain3 later)
[ "$n" -lt 5 ] || fail "S's notice stayed on screen ($n corner samples still changed)"
kill -TERM "$lamp"
pid_gone 5 "$lamp" || fail "still running 5 s after SIGTERM"
wait "$lamp" || fail "exit status $? after SIGTERM"

# A warning (here xscreensaver's page asking for more wax than box2d holds) is on the lamp
# for a while, not only in a log: the corner shows it where the first lamp had none.
"$lavalamp" --window --geometry 300x450 --seed 1 --backend box2d --quality ultra \
    --amount 5 2>"$tmp/clamp" &
lamp=$!; pids="$pids $lamp"
poll 20 mapped || fail "no lavalamp window for the clamped amount"
win=$(xwininfo -name lavalamp | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
sleep 1
"$xtool" key "$win" p || fail "xtool key p"
sleep 0.5; snap clamped
grep -q "warning: --amount 5: bodies 2400 is outside box2d's 1..1000; using 1000" "$tmp/clamp" ||
    { cat "$tmp/clamp"; fail "no clamp warning on stderr"; }
n=$(corner_changed plain clamped)
[ "$n" -gt 20 ] || fail "the clamp warning is not on screen ($n of 2800 corner samples changed)"
kill -TERM "$lamp"
pid_gone 5 "$lamp" || fail "still running 5 s after SIGTERM"
wait "$lamp" || fail "exit status $? after SIGTERM"
echo "keys: ok"
