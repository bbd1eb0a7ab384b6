#!/bin/sh
# `make soak`: every backend headless at a high time scale for its share of SOAK_SECONDS of
# wall time (default 600), one after the other. Fails unless, for each: no --stats line shows
# wax outside the glass or a non-finite value, no restart was needed, resident memory grows
# under SOAK_RSS_KB (1024) after the warm-up (the first fifth, and three frames drawn), CPU per simulated second (the
# frame time, as every frame covers the same simulated time) in the last quarter is within
# SOAK_CREEP (1.5) times the second quarter's, and SIGTERM ends it as an interrupted
# headless run ends: status 143 (128 + SIGTERM), saying so.
# Not part of `make test` (it is long); CI runs a short one. See docs/RELIABILITY.md.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
SOAK_SECONDS=${SOAK_SECONDS:-600}
SOAK_RSS_KB=${SOAK_RSS_KB:-1024}
SOAK_CREEP=${SOAK_CREEP:-1.5}
lavalamp="$BUILD/lavalamp"
logs="$BUILD/tests/logs"
mkdir -p "$logs"
tmp=$(mktemp -d)
pid=""
isolate_trap '[ -n "$pid" ] && kill -KILL $pid 2>/dev/null; rm -rf "$tmp"'
tck=$(getconf CLK_TCK)

names=""
for so in "$BUILD"/backends/*.so; do
    [ -f "$so" ] && names="$names $(basename "$so" .so)"
done
[ -n "$names" ] || { echo "soak: no backends in $BUILD/backends"; exit 1; }
count=$(echo $names | wc -w)
share=$(( SOAK_SECONDS / count ))
[ "$share" -ge 10 ] || { echo "soak: SOAK_SECONDS=$SOAK_SECONDS leaves under 10 s a backend"; exit 2; }

# sample PID CSV: "seconds,rss_kb,cpu_ticks,simulated_seconds" of the running program.
sample() {
    rss=$(sed -n 's/^VmRSS:[[:space:]]*\([0-9]*\) kB/\1/p' "/proc/$1/status" 2>/dev/null)
    # utime and stime: fields 14 and 15, counted after the ")" that ends the name.
    cpu=$(sed 's/.*) //' "/proc/$1/stat" 2>/dev/null | awk '{ print $12 + $13 }')
    sim=$(tail -n 1 "$2" 2>/dev/null | cut -d, -f1)
    case $sim in [0-9]*) ;; *) sim=0 ;; esac
    [ -n "$rss" ] && [ -n "$cpu" ] && echo "$(( $(date +%s) - started )),$rss,$cpu,$sim"
}

failed=""
for name in $names; do
    stats="$logs/soak-$name.csv"
    samples="$logs/soak-$name-samples.csv"
    err="$logs/soak-$name.log"
    # 10 simulated seconds a frame (--time-scale / --rate); headless, steps are never
    # dropped, so the backend runs as fast as it can.
    "$lavalamp" --headless --backend "$name" --size 96x144 --time-scale 1000 --rate 100 \
        --frames 100000000 --stats "$stats" --output "$tmp/$name.png" >/dev/null 2>"$err" &
    pid=$!
    started=$(date +%s)
    echo "seconds,rss_kb,cpu_ticks,simulated_seconds" >"$samples"
    while [ $(( $(date +%s) - started )) -lt "$share" ] && kill -0 $pid 2>/dev/null; do
        sleep 1
        sample $pid "$stats" >>"$samples"
    done
    kill -TERM $pid 2>/dev/null
    wait $pid
    status=$?
    pid=""
    verdict=$(awk -F, -v rss_limit="$SOAK_RSS_KB" -v creep="$SOAK_CREEP" -v tck="$tck" \
        -v frame_sim=10 -v status="$status" -v stats="$stats" -f tests/soak/verdict.awk "$stats" "$samples")
    grep -q "non-finite value" "$err" && verdict="FAIL ${verdict#* } (restarted after a non-finite value)"
    grep -q "interrupted by SIGTERM after" "$err" ||
        verdict="FAIL ${verdict#* } (SIGTERM not said)"
    echo "soak: $name: $verdict"
    case $verdict in PASS*) ;; *) failed="$failed $name"; sed 's/^/    | /' "$err" | tail -n 5 ;; esac
done
echo "soak: samples in $logs/soak-NAME-samples.csv, stats in $logs/soak-NAME.csv"
[ -z "$failed" ] || { echo "soak: failed:$failed"; exit 1; }
