# --window-id and --root with $XSCREENSAVER_WINDOW under a private Xvfb: the lamp is drawn
# into a window the test made (and no window of its own), follows that window's size, exits
# 0 quietly when the window is destroyed, and promptly and cleanly on SIGTERM and SIGINT.
. tests/lib/xtest.sh

# new_window WxH: a window made by someone else (xtool holds it until killed): sets $win.
new_window() {
    rm -f "$tmp/id"
    "$xtool" create "$1" "test window" >"$tmp/id" &
    pids="$pids $!"
    poll 10 test -s "$tmp/id" || fail "xtool create $1"
    win=$(cat "$tmp/id")
}
# drawn WINDOW REF: the window shows the reference's lamp.
drawn() {
    "$xtool" snap "$1" "$tmp/shot.png" && "$xtool" lamp "$tmp/shot.png" "$2"
}
# stopped PID SIGNAL: sends it, waits; prints the milliseconds it took; fails unless exit 0.
stopped() {
    ( sleep 5; kill -KILL "$1" 2>/dev/null ) &
    watchdog=$!
    t0=$(ms_now)
    kill "-$2" "$1"
    wait "$1"
    status=$?
    t1=$(ms_now)
    kill "$watchdog" 2>/dev/null
    echo "exit status $status, $(( t1 - t0 )) ms after SIG$2"
    [ "$status" -eq 0 ] || fail "exit status $status after SIG$2 (137: still running after 5 s)"
    # The aim is 200 ms; the bound leaves room for a loaded machine.
    [ $(( t1 - t0 )) -le 1000 ] || fail "took $(( t1 - t0 )) ms to stop after SIG$2"
}
no_x_errors() {
    ! grep -E "X Error|XIO|BadWindow|BadDrawable|BadMatch" "$tmp/err" ||
        fail "X errors reported"
}

"$lavalamp" --headless --size 320x240 --output "$tmp/ref-320.png" >/dev/null || fail "reference"
"$lavalamp" --headless --size 400x300 --output "$tmp/ref-400.png" >/dev/null || fail "reference"
start_xvfb

# 0. An input-only window cannot be drawn in: a message naming it, exit status 1, and no X
# error from a library (Xlib's default handler ended the lamp with "BadGC").
rm -f "$tmp/id"
"$xtool" create-input-only 320x240 >"$tmp/id" &
holder=$!; pids="$pids $holder"
poll 10 test -s "$tmp/id" || fail "xtool create-input-only"
win=$(cat "$tmp/id")
timeout 20 "$lavalamp" --window-id "$win" 2>"$tmp/err"
status=$?
[ $status -eq 1 ] || { cat "$tmp/err"; fail "exit status $status for an input-only window"; }
grep -q "cannot draw into the given window: X window $win is input-only" "$tmp/err" ||
    { cat "$tmp/err"; fail "no word of the input-only window"; }
[ "$(wc -l <"$tmp/err")" -eq 1 ] || { cat "$tmp/err"; fail "more than the one line"; }
kill "$holder"; wait "$holder" 2>/dev/null
echo "input-only window: refused with one line, exit status 1"

# 1. The daemon's single-dash forms and flags, a decimal id; the window grows; destroyed.
new_window 320x240
"$lavalamp" -window-id "$(printf %d "$win")" -delay 20000 -install -visual default -mono \
    2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 drawn "$win" "$tmp/ref-320.png" || { drawn "$win" "$tmp/ref-320.png"; fail "no lamp in the window"; }
children=$(xwininfo -root -children | grep -c '^ *0x')
[ "$children" -eq 1 ] || { xwininfo -root -children; fail "lavalamp made a window of its own"; }
"$xtool" resize "$win" 400 300 || fail "resize"
poll 20 drawn "$win" "$tmp/ref-400.png" || { drawn "$win" "$tmp/ref-400.png"; fail "the lamp did not follow the new size"; }
"$xtool" destroy "$win" || fail "destroy"
pid_gone 5 "$lamp" || fail "still running 5 s after its window was destroyed"
wait "$lamp" || fail "exit status $? after the window was destroyed"
no_x_errors
echo "window destroyed: exit status 0, nothing printed"

# 2. --root takes $XSCREENSAVER_WINDOW (hex), as under the daemon; SIGTERM.
new_window 320x240
XSCREENSAVER_WINDOW=$win "$lavalamp" --root 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 drawn "$win" "$tmp/ref-320.png" || fail "no lamp in \$XSCREENSAVER_WINDOW"
stopped "$lamp" TERM
no_x_errors

# 3. --window-id (hex); unmapped for 2 s it pauses (no physics: --stats has a line per
# simulated second; started cold, so none run ahead) and draws again once mapped; SIGINT.
t_start=$(ms_now)
"$lavalamp" --window-id "$win" --start cold --stats "$tmp/stats.csv" 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
poll 20 drawn "$win" "$tmp/ref-320.png" || fail "no lamp with --window-id"
"$xtool" unmap "$win" || fail "xtool unmap"
sleep 2
"$xtool" map "$win" || fail "xtool map"
poll 20 drawn "$win" "$tmp/ref-320.png" || fail "no lamp after the window was mapped again"
stopped "$lamp" INT
no_x_errors
seconds=$(( $(wc -l <"$tmp/stats.csv") - 1 ))
wall=$(( ($(ms_now) - t_start) / 1000 ))
[ "$seconds" -le $(( wall - 2 )) ] ||
    fail "$seconds simulated seconds in $wall s with 2 s unmapped: it did not pause"

# 4. A window that does not exist: a message, status 1.
"$lavalamp" --window-id 0x7ffffff >"$tmp/out" 2>&1 && fail "a missing window was accepted"
grep -q "no X window 0x7ffffff" "$tmp/out" || { cat "$tmp/out"; fail "no message for a missing window"; }
echo "window-id: ok"
