# Sourced by shell tests that need a display: start_xvfb starts a private Xvfb on a free
# display number and sets DISPLAY; stop_xvfb (call it from the test's EXIT trap) stops it.
# Xvfb picks the number itself (-displayfd), so tests running at the same time never share
# (or kill) one another's server; -noreset keeps it from resetting whenever its last client
# leaves, which refuses a client connecting at that moment. $XVFB_SCREEN sets the screen.
xvfb_pid=""
stop_xvfb() {
    [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null && wait "$xvfb_pid" 2>/dev/null
    xvfb_pid=""
}
start_xvfb() {
    command -v Xvfb >/dev/null 2>&1 || { echo "Xvfb is not installed (packaging/install-deps.sh installs it)"; exit 1; }
    # A server that has just gone (another test's, killed) can leave its number looking free
    # while its socket is still bound: the new server then announces the number but cannot
    # listen on it. Such a start is retried.
    attempt=0
    while :; do
        attempt=$((attempt + 1))
        xvfb_fd_file=$(mktemp)
        Xvfb -displayfd 3 -screen 0 "${XVFB_SCREEN:-1024x768x24}" -nolisten tcp -noreset \
            3>"$xvfb_fd_file" >"${XVFB_LOG:-/dev/null}" 2>&1 &
        xvfb_pid=$!
        i=0
        # The number is written once the server accepts connections.
        while [ ! -s "$xvfb_fd_file" ]; do
            i=$((i + 1))
            if [ $i -gt 100 ] || ! kill -0 "$xvfb_pid" 2>/dev/null; then
                rm -f "$xvfb_fd_file"
                echo "Xvfb did not start"
                exit 1
            fi
            sleep 0.1
        done
        n=$(cat "$xvfb_fd_file")
        rm -f "$xvfb_fd_file"
        sleep 0.1
        if kill -0 "$xvfb_pid" 2>/dev/null && [ -S "/tmp/.X11-unix/X$n" ]; then
            export DISPLAY=":$n"
            return 0
        fi
        stop_xvfb
        [ $attempt -ge 5 ] && { echo "Xvfb announced :$n but does not serve it"; exit 1; }
        sleep 0.5
    done
}
