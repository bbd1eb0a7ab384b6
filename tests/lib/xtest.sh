# Sourced by the tests that drive lavalamp's windows under a private Xvfb: the program and the
# xtool helper, a temporary directory, PIDs to kill on exit (add to $pids), and fail().
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
. tests/lib/xvfb.sh
. tests/lib/poll.sh
lavalamp="$BUILD/lavalamp"
xtool="$BUILD/tests/support/xtool"
tmp=$(mktemp -d)
pids=""
cleanup() {
    for p in $pids; do kill -KILL "$p" 2>/dev/null; done
    stop_xvfb
    wait 2>/dev/null
    rm -rf "$tmp"
}
isolate_trap cleanup
fail() {
    echo "FAIL: $*"
    [ -f "$tmp/err" ] && sed 's/^/  lavalamp: /' "$tmp/err"
    echo "  DISPLAY=${DISPLAY:-}; X sockets: $(ls /tmp/.X11-unix 2>/dev/null | tr '\n' ' ')"
    [ -s "$tmp/xvfb.log" ] && sed 's/^/  Xvfb: /' "$tmp/xvfb.log"
    exit 1
}
