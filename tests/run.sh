#!/bin/sh
# Runs every test program given as arguments, then every tests/*.sh script, and prints one
# line per test and a summary; exits non-zero if any failed. Logs go to $BUILD/tests/logs/.
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
logs="$BUILD/tests/logs"
# Sanitizer builds: any report fails the test; leaks inside the GL, X and D-Bus libraries
# (not ours to fix) are suppressed by tests/lsan.supp.
export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
export LSAN_OPTIONS="${LSAN_OPTIONS:-suppressions=$(pwd)/tests/lsan.supp:print_suppressions=0}"
mkdir -p "$logs"
failed=""
passed=0
run_one() {
    name=$1; shift
    log="$logs/$name.log"
    start=$(date +%s)
    if "$@" >"$log" 2>&1; then
        passed=$((passed + 1))
        printf 'PASS  %-28s %4ss\n' "$name" $(( $(date +%s) - start ))
    else
        failed="$failed $name"
        printf 'FAIL  %-28s %4ss  (log: %s)\n' "$name" $(( $(date +%s) - start )) "$log"
        tail -n 25 "$log" | sed 's/^/      | /'
    fi
}
for test in "$@"; do
    run_one "$(basename "$test")" "$test"
done
for script in tests/*.sh; do
    [ "$script" = tests/run.sh ] && continue
    [ -f "$script" ] || continue
    run_one "$(basename "$script" .sh)" env BUILD="$BUILD" sh "$script"
done
if [ -n "$failed" ]; then
    echo "FAILED:$failed ($passed passed)"
    exit 1
fi
echo "all $passed tests passed"
