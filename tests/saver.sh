# lavalamp --fullscreen --saver under a private Xvfb: it covers the screen, and a key, a button
# or pointer motion beyond a few pixels ends it with status 0; a twitch of the pointer does not.
. tests/lib/xtest.sh
export XVFB_LOG="$tmp/xvfb.log"

# saver: starts one, waits until its window covers the screen and shows the lamp; sets
# $lamp and $win.
drawn() { "$xtool" snap "$win" "$tmp/shot.png" && "$xtool" lamp "$tmp/shot.png" "$tmp/ref.png"; }
find_window() {
    win=$(xwininfo -name lavalamp 2>/dev/null | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
    [ -n "$win" ] && xwininfo -id "$win" | grep -q "Width: 1024" &&
        xwininfo -id "$win" | grep -q "Height: 768"
}
saver() {
    "$lavalamp" --fullscreen --saver 2>"$tmp/err" &
    lamp=$!; pids="$pids $lamp"
    poll 20 find_window || { xwininfo -root -tree; fail "no fullscreen window"; }
    poll 20 drawn || { drawn; fail "no lamp on the screen"; }
}
# ends HOW: the saver has quit by itself, with status 0.
ends() {
    pid_gone 5 "$lamp" || fail "$1 did not end the saver"
    wait "$lamp" || fail "exit status $? after $1"
}

"$lavalamp" --headless --size 1024x768 --output "$tmp/ref.png" >/dev/null || fail "reference"
start_xvfb
"$xtool" warp 500 400

saver
"$xtool" key "$win" space || fail "xtool key"
ends "a key"

saver
"$xtool" button "$win" 1 500 400 || fail "xtool button"
ends "a button"

saver
sleep 1
"$xtool" warp 503 402
sleep 1
kill -0 "$lamp" 2>/dev/null || fail "a 3-pixel twitch ended the saver"
"$xtool" warp 560 440
ends "pointer motion"
echo "saver: ok"
