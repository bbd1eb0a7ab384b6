# Sourced by shell tests that wait for something: poll SECONDS COMMAND... runs COMMAND every
# 0.1 s until it succeeds (status 0) or SECONDS have passed (status 1); ms_now prints a
# monotonic-enough clock in milliseconds; pid_gone SECONDS PID waits for a process to end.
poll() {
    limit=$1; shift
    deadline=$(( $(date +%s) + limit ))
    while ! "$@" >/dev/null 2>&1; do
        [ "$(date +%s)" -ge "$deadline" ] && return 1
        sleep 0.1
    done
    return 0
}
ms_now() {
    echo $(( $(date +%s%N) / 1000000 ))
}
pid_gone() {
    poll "$1" sh -c "! kill -0 $2"
}
