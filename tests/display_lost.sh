# The X server going away under a running lamp: a saver (and a hack in someone else's window)
# ends quietly with status 0, a window with status 1; nothing printed, no core dump (a crash
# would end it by a signal: status 128 and up).
. tests/lib/xtest.sh
export XVFB_LOG="$tmp/xvfb.log"

# lost STATUS ARGS...: runs lavalamp ARGS on a fresh Xvfb, kills the server once the lamp is
# drawing, and expects STATUS within 5 s and an empty stderr.
lost() {
    want=$1; shift
    rm -f "$tmp/stats.csv"   # the last run's lines must not count as this one drawing
    start_xvfb
    "$lavalamp" "$@" --start cold --stats "$tmp/stats.csv" 2>"$tmp/err" &
    lamp=$!; pids="$pids $lamp"
    # Drawing: a stats line a simulated second (started cold: none written before the
    # window opens).
    poll 30 test -s "$tmp/stats.csv" || fail "$*: never drew"
    poll 30 sh -c "[ \$(wc -l <'$tmp/stats.csv') -ge 3 ]" || fail "$*: never drew"
    # TERM, not KILL: the server drops its clients just the same, and removes its lock and
    # socket, so the next start_xvfb cannot pick a dead display number.
    kill -TERM "$xvfb_pid"; wait "$xvfb_pid" 2>/dev/null; xvfb_pid=""
    pid_gone 5 "$lamp" || fail "$*: still running 5 s after the X server went away"
    wait "$lamp"
    status=$?
    [ "$status" -eq "$want" ] || fail "$*: exit status $status, expected $want"
    [ ! -s "$tmp/err" ] || fail "$*: printed something"
    # --stats is whole to its last line.
    [ "$(tail -c 1 "$tmp/stats.csv" | od -An -c | tr -d ' ')" = '\n' ] ||
        fail "$*: --stats cut mid-line"
    echo "$*: exit status $status, quiet"
}
lost 0 --fullscreen --saver
lost 1 --window --geometry 160x240
lost 0 --root
echo "display_lost: ok"
