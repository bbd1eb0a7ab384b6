#!/bin/sh
# Valgrind memcheck on a short headless run of every backend (build/backends/*.so): no memory
# errors and no definite leaks. Third-party noise only is suppressed (tests/valgrind.supp).
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
FRAMES=${MEMCHECK_FRAMES:-3}
SIZE=${MEMCHECK_SIZE:-160x240}
if [ "${MEMCHECK:-1}" = 0 ]; then
    echo "memcheck: skipped (MEMCHECK=0)"
    exit 0
fi
case $BUILD in
    *sanitize*) echo "memcheck: not run on a sanitizer build (valgrind and ASan do not mix);" \
                     "ASan checks this build instead"; exit 0 ;;
esac
if ! command -v valgrind >/dev/null 2>&1; then
    echo "memcheck: valgrind is missing: sh packaging/install-deps.sh installs it"
    exit 1
fi
tmp=$(mktemp -d)
isolate_trap 'rm -rf "$tmp"'
logs="$BUILD/tests/logs"
mkdir -p "$logs"
JOBS=${MEMCHECK_JOBS:-2}

# One backend under valgrind; its result goes to $tmp/NAME.result for the summary.
check_one() {
    name=$1
    log="$logs/memcheck-$name.log"
    start=$(date +%s)
    # llvmpipe's rasterizer threads only slow valgrind down (it runs one thread at a time).
    LP_NUM_THREADS=0 valgrind -q --error-exitcode=1 --errors-for-leak-kinds=definite \
        --leak-check=full --show-leak-kinds=definite \
        --suppressions="$(pwd)/tests/valgrind.supp" --log-file="$log" \
        "$BUILD/lavalamp" --headless --backend "$name" --size "$SIZE" --frames "$FRAMES" \
        --output "$tmp/$name.png" >"$tmp/$name.out" 2>&1
    status=$?
    took=$(( $(date +%s) - start ))
    if [ "$status" -eq 0 ] && [ -s "$tmp/$name.png" ]; then
        echo "memcheck: $name: clean ($FRAMES frames at $SIZE, ${took}s)" >"$tmp/$name.result"
    else
        { echo "memcheck: $name: FAILED (exit $status, ${took}s; log: $log)"
          cat "$tmp/$name.out"
          head -n 60 "$log"; } >"$tmp/$name.result"
        : >"$tmp/$name.failed"
    fi
}

# Most of the cost is LLVM compiling llvmpipe's shaders under valgrind (about 28 s of CPU
# with a cold Mesa shader cache, 11 s with a warm one), and a cold cache sometimes leaves one
# of Mesa's own blocks behind as it fills (tests/valgrind.supp). So each backend's frame is
# drawn once without valgrind first, to fill the cache; then they run $JOBS at a time.
for plugin in "$BUILD"/backends/*.so; do
    [ -f "$plugin" ] || continue
    "$BUILD/lavalamp" --headless --backend "$(basename "$plugin" .so)" --size "$SIZE" \
        --frames 1 --output "$tmp/warm.png" >/dev/null 2>&1
done
names=""
count=0
running=0
for plugin in "$BUILD"/backends/*.so; do
    [ -f "$plugin" ] || continue
    name=$(basename "$plugin" .so)
    names="$names $name"
    count=$((count + 1))
    check_one "$name" &
    running=$((running + 1))
    if [ "$running" -ge "$JOBS" ]; then
        wait
        running=0
    fi
done
wait
failed=""
for name in $names; do
    cat "$tmp/$name.result"
    [ -f "$tmp/$name.failed" ] && failed="$failed $name"
done
[ "$count" -gt 0 ] || { echo "memcheck: no backends in $BUILD/backends"; exit 1; }
[ -z "$failed" ] || { echo "memcheck: failed:$failed"; exit 1; }
echo "memcheck: $count backends clean"
