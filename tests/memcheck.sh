#!/bin/sh
# Valgrind memcheck on a short headless run of every backend (build/backends/*.so): no memory
# errors and no definite leaks. Third-party noise only is suppressed (tests/valgrind.supp).
set -u
BUILD=${BUILD:-build}
FRAMES=${MEMCHECK_FRAMES:-3}
SIZE=${MEMCHECK_SIZE:-160x240}
case $BUILD in
    *sanitize*) echo "memcheck: not run on a sanitizer build (valgrind and ASan do not mix);" \
                     "ASan checks this build instead"; exit 0 ;;
esac
if ! command -v valgrind >/dev/null 2>&1; then
    echo "memcheck: valgrind is missing: sh packaging/install-deps.sh --memcheck"
    exit 1
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
logs="$BUILD/tests/logs"
mkdir -p "$logs"
failed=""
count=0
for plugin in "$BUILD"/backends/*.so; do
    [ -f "$plugin" ] || continue
    name=$(basename "$plugin" .so)
    log="$logs/memcheck-$name.log"
    start=$(date +%s)
    # llvmpipe's rasterizer threads only slow valgrind down (it runs one thread at a time).
    LP_NUM_THREADS=0 valgrind -q --error-exitcode=1 --errors-for-leak-kinds=definite \
        --leak-check=full --show-leak-kinds=definite --track-origins=yes \
        --suppressions="$(pwd)/tests/valgrind.supp" --log-file="$log" \
        "$BUILD/lavalamp" --headless --backend "$name" --size "$SIZE" --frames "$FRAMES" \
        --output "$tmp/$name.png" >"$tmp/$name.out" 2>&1
    status=$?
    took=$(( $(date +%s) - start ))
    count=$((count + 1))
    if [ "$status" -eq 0 ] && [ -s "$tmp/$name.png" ]; then
        echo "memcheck: $name: clean ($FRAMES frames at $SIZE, ${took}s)"
    else
        echo "memcheck: $name: FAILED (exit $status, ${took}s; log: $log)"
        cat "$tmp/$name.out"
        head -n 60 "$log"
        failed="$failed $name"
    fi
done
[ "$count" -gt 0 ] || { echo "memcheck: no backends in $BUILD/backends"; exit 1; }
[ -z "$failed" ] || { echo "memcheck: failed:$failed"; exit 1; }
echo "memcheck: $count backends clean"
