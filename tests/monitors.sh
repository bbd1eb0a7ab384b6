# Every monitor, under a private Xvfb split into two RandR monitors (as xrandr --setmonitor
# does): --fullscreen covers each with a lamp of its own (its own seed, so not twins),
# --saver's motion over either ends both, --monitor N takes one, a monitor that is not there
# is named with the range, and SIGTERM to the first lamp ends the other too.
. tests/lib/xtest.sh
export XVFB_LOG="$tmp/xvfb.log"
XVFB_SCREEN=2048x768x24
export XVFB_SCREEN

"$lavalamp" --headless --size 1024x768 --output "$tmp/ref.png" >/dev/null || fail "reference"
start_xvfb
"$xtool" monitors 1024x768+0+0 1024x768+1024+0 || fail "xtool monitors"
"$xtool" warp 500 400

# lamps: the lavalamp windows, one line each: "ID WxH+X+Y", sorted by X.
lamps() {
    xwininfo -root -tree | sed -n 's/^ *\(0x[0-9a-f]*\) "lavalamp": .* \([0-9]*x[0-9]*+[0-9]*+[0-9]*\)  .*/\1 \2/p' |
        sort -t+ -k2 -n
}
two_lamps() {
    [ "$(lamps | sed 's/^[^ ]* //' | tr '\n' ' ')" = "1024x768+0+0 1024x768+1024+0 " ]
}
drawn() {
    for id in $(lamps | cut -d' ' -f1); do
        "$xtool" snap "$id" "$tmp/$id.png" && "$xtool" lamp "$tmp/$id.png" "$tmp/ref.png" ||
            return 1
    done
}

"$lavalamp" --fullscreen --fps --stats "$tmp/stats.csv" 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 two_lamps || { lamps; fail "not one window on each monitor"; }
poll 20 drawn || { drawn; fail "no lamp drawn on each monitor"; }
set -- $(lamps | cut -d' ' -f1)
n=$("$xtool" diff "$tmp/$1.png" "$tmp/$2.png" 24)
[ "$n" -gt 500 ] || fail "the two monitors show the same picture ($n pixels differ)"
kill -TERM "$lamp"
pid_gone 5 "$lamp" || fail "still running 5 s after SIGTERM"
wait "$lamp" || fail "exit status $? after SIGTERM"
poll 5 sh -c "! xwininfo -root -tree | grep -q '\"lavalamp\"'" ||
    fail "the second monitor's lamp outlived the first"
seeds=$(sed -n 's/.*  seed \([0-9]*\)$/\1/p' "$tmp/err" | sort -u | wc -l)
[ "$seeds" = 2 ] || fail "expected two seeds, one a monitor: $(grep seed "$tmp/err")"
# --stats is written by the first lamp alone: one header, and one line a simulated second.
[ "$(grep -c '^time,' "$tmp/stats.csv")" = 1 ] || fail "--stats written by more than one lamp"
awk -F, 'NR > 1 && $1 != sprintf("%.3f", NR - 1) { bad = 1 } END { exit bad }' "$tmp/stats.csv" ||
    { head -5 "$tmp/stats.csv"; fail "--stats lines from two lamps interleaved"; }
echo "fullscreen: a lamp on each monitor, two seeds, --stats from the first alone; SIGTERM ends both"

# The saver: motion over the second monitor ends both lamps, with status 0.
"$lavalamp" --saver 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 two_lamps || { lamps; fail "the saver does not cover each monitor"; }
poll 20 drawn || fail "the saver draws no lamp on each monitor"
sleep 1
"$xtool" warp 1500 400
sleep 0.3
"$xtool" warp 1560 440
pid_gone 5 "$lamp" || fail "motion on the second monitor did not end the saver"
wait "$lamp" || fail "exit status $? after motion on the second monitor"
echo "saver: motion on the second monitor ends both"

# The root window: a lamp in the middle of each monitor (not one across the seam), each its
# own; both end with SIGTERM to the first.
root_drawn() {
    "$xtool" snap root "$tmp/left.png" 1024x768+0+0 &&
        "$xtool" lamp "$tmp/left.png" "$tmp/ref.png" &&
        "$xtool" snap root "$tmp/right.png" 1024x768+1024+0 &&
        "$xtool" lamp "$tmp/right.png" "$tmp/ref.png"
}
env -u XSCREENSAVER_WINDOW "$lavalamp" --root --fps 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 root_drawn || { root_drawn; fail "the root does not show a lamp on each monitor"; }
n=$("$xtool" diff "$tmp/left.png" "$tmp/right.png" 24)
[ "$n" -gt 500 ] || fail "the root's two monitors show the same picture ($n pixels differ)"
second=$(pgrep -f -- "--root --fps --monitor 1 --seed")
[ -n "$second" ] || fail "no lamp process for monitor 1"
kill -TERM "$lamp"
pid_gone 5 "$lamp" || fail "--root still running 5 s after SIGTERM"
wait "$lamp" || fail "--root: exit status $? after SIGTERM"
pid_gone 5 "$second" || fail "monitor 1's root lamp outlived the first"
echo "root: a lamp on each monitor"

# One monitor asked for: that one only; one past the last: its range.
"$lavalamp" --fullscreen --monitor 1 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
one_lamp() { [ "$(lamps | sed 's/^[^ ]* //' | tr '\n' ' ')" = "1024x768+1024+0 " ]; }
poll 20 one_lamp || { lamps; fail "--monitor 1 is not the second monitor alone"; }
kill -TERM "$lamp"; wait "$lamp"
if "$lavalamp" --fullscreen --monitor 2 2>"$tmp/err"; then fail "--monitor 2 ran"; fi
grep -q "monitor 2: this screen has 2 monitors (0..1)" "$tmp/err" || fail "no range for --monitor 2"
echo "monitors: ok"
