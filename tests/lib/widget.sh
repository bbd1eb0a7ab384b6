# Sourced by the widget's tests after tests/lib/xtest.sh: its settings file ($cfg), finding
# its window and stopping it.
cfg="$XDG_CONFIG_HOME/lavalamp/widget.cfg"
# widget_window: sets $win once the widget's window is mapped.
mapped() { xwininfo -name "lavalamp widget" 2>/dev/null | grep -q "IsViewable"; }
widget_window() {
    poll 20 mapped || fail "no widget window"
    win=$(xwininfo -name "lavalamp widget" | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
}
# stop PID: SIGTERM, clean exit.
stop() {
    kill -TERM "$1"
    pid_gone 5 "$1" || fail "the widget still runs 5 s after SIGTERM"
    wait "$1" || fail "exit status $? after SIGTERM"
}
