# Sourced by shell tests that need a display: start_xvfb starts a private Xvfb on a free
# display number and sets DISPLAY; stop_xvfb (call it from the test's EXIT trap) stops it.
xvfb_pid=""
stop_xvfb() {
    [ -n "$xvfb_pid" ] && kill "$xvfb_pid" 2>/dev/null && wait "$xvfb_pid" 2>/dev/null
    xvfb_pid=""
}
start_xvfb() {
    command -v Xvfb >/dev/null 2>&1 || { echo "Xvfb is not installed (packaging/install-deps.sh installs it)"; exit 1; }
    n=90
    while [ -e "/tmp/.X11-unix/X$n" ] || [ -e "/tmp/.X$n-lock" ]; do n=$((n + 1)); done
    Xvfb ":$n" -screen 0 1024x768x24 -nolisten tcp >"${XVFB_LOG:-/dev/null}" 2>&1 &
    xvfb_pid=$!
    i=0
    while [ ! -e "/tmp/.X11-unix/X$n" ]; do
        i=$((i + 1))
        [ $i -gt 100 ] && { echo "Xvfb :$n did not start"; exit 1; }
        sleep 0.1
    done
    export DISPLAY=":$n"
}
