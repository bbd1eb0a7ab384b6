#!/bin/sh
# Windowed figures against xscreensaver's lavalite, both measured in this one run under one
# private Xvfb (Mesa llvmpipe, the same window size): the frame rate unthrottled
# (lavalite --delay 0, lavalamp --delay 0), and the CPU used capped (lavalite at its default
# delay, lavalamp at 30 fps); the box2d backend's CPU in a small window at 30 fps, in the
# default look and the plain one; the default lamp fullscreen at 1920x1080 at 30 fps (with
# the frame budget's coarsest level) and unthrottled against lavalite on the whole screen; the
# desk widget at 30 fps; and fullscreen on a 3840x2160 screen, unthrottled and at 30 fps. Last,
# the cost goals, each row beside its goal.
# `make bench-desktop`; SECONDS_EACH= sets the measured time.
# Writes $OUT/desktop.csv: bench/results by default (the tracked figures), and
# $(B)/bench/results-quick for `make bench BENCH=quick`. Prints figures; asserts nothing
# (timings are not tests).
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
OUT=${OUT:-bench/results}
SECONDS_EACH=${SECONDS_EACH:-10}
# On a display lavalamp starts warm (--start warm: its physics run ahead, within a second,
# until the wax is up), so its warm-up, like lavalite's (scripted blobs and a full-grid surface
# that cost the same from the first frames), only has to pass its start-up.
WARMUP=${WARMUP:-5}
LAVALITE_WARMUP=${LAVALITE_WARMUP:-5}
SIZE=${SIZE:-600x900}
lavalamp="$BUILD/lavalamp"
shim="$(pwd)/$BUILD/bench/swapcount.so"
lavalite=/usr/libexec/xscreensaver/lavalite
[ -x "$lavalite" ] || { echo "bench/desktop.sh: $lavalite is not installed (xscreensaver-gl)"; exit 1; }
XVFB_SCREEN=1920x1080x24
. tests/lib/xvfb.sh
tmp=$(mktemp -d)
isolate_trap 'stop_xvfb; rm -rf "$tmp"'
start_xvfb
hz=$(getconf CLK_TCK)

cpu_ticks() { # utime + stime of every thread of process $1
    awk '{ sub(/.*\) /, ""); print $12 + $13 }' "/proc/$1/stat" 2>/dev/null || echo 0
}

# measure NAME WARM COMMAND...: runs it for WARM + SECONDS_EACH seconds; sets $cpu (share of
# one core over the measured seconds) and leaves its stderr in $tmp/NAME.err.
measure() {
    name=$1; warm=$2; shift 2
    SWAPCOUNT_OUT="$tmp/$name.swaps" "$@" >"$tmp/$name.out" 2>"$tmp/$name.err" &
    pid=$!
    sleep "$warm"
    c0=$(cpu_ticks $pid); t0=$(date +%s.%N)
    sleep "$SECONDS_EACH"
    c1=$(cpu_ticks $pid); t1=$(date +%s.%N)
    kill -TERM $pid 2>/dev/null
    # lavalite can deadlock in its exit (Mesa's threads): a few seconds' grace, then KILL.
    for i in 1 2 3 4 5 6; do kill -0 $pid 2>/dev/null || break; sleep 0.5; done
    if kill -0 $pid 2>/dev/null; then
        echo "desktop: $name did not exit 3 s after SIGTERM; killed" >&2
        kill -KILL $pid 2>/dev/null
    fi
    wait $pid 2>/dev/null
    cpu=$(echo "$c0 $c1 $t0 $t1 $hz" | awk '{ printf "%.1f", 100 * ($2 - $1) / $5 / ($4 - $3) }')
}
swap_fps() { awk '{ if ($2 > 0) printf "%.1f", $1 / $2; else print 0 }' "$tmp/$1.swaps" 2>/dev/null || echo 0; }
own_fps() { sed -n 's/.* fps \([0-9.]*\).*/\1/p' "$tmp/$1.err" | tail -n 1; }

echo "desktop: ${SIZE} window, warm-up ${WARMUP} s (lavalite ${LAVALITE_WARMUP} s) then ${SECONDS_EACH} s each; Xvfb $DISPLAY" >&2
measure lavalite_fast "$LAVALITE_WARMUP" env LD_PRELOAD="$shim" "$lavalite" --window --geometry "$SIZE" --delay 0
lavalite_fps=$(swap_fps lavalite_fast); lavalite_fast_cpu=$cpu
measure lavalamp_fast "$WARMUP" "$lavalamp" --window --geometry "$SIZE" --delay 0 --fps --seed 1
lavalamp_fps=$(own_fps lavalamp_fast); lavalamp_fast_cpu=$cpu
measure lavalite_capped "$LAVALITE_WARMUP" env LD_PRELOAD="$shim" "$lavalite" --window --geometry "$SIZE"
lavalite_capped_fps=$(swap_fps lavalite_capped); lavalite_capped_cpu=$cpu
measure lavalamp_capped "$WARMUP" "$lavalamp" --window --geometry "$SIZE" --rate 30 --fps --seed 1
lavalamp_capped_fps=$(own_fps lavalamp_capped); lavalamp_capped_cpu=$cpu
# The 2D backend's own goal: under 5% of one core at 30 fps in a 320x480 window.
measure box2d_small "$WARMUP" "$lavalamp" --window --geometry 320x480 --rate 30 --fps --seed 1 --backend box2d
box2d_small_fps=$(own_fps box2d_small); box2d_small_cpu=$cpu
# The same in the plain look (docs/LOOKS.md): what the lit look's light costs the smallest lamp.
measure box2d_plain "$WARMUP" "$lavalamp" --window --geometry 320x480 --rate 30 --fps --seed 1 --backend box2d --look plain
box2d_plain_fps=$(own_fps box2d_plain); box2d_plain_cpu=$cpu
# Fullscreen on the 1920x1080 screen: whether 30 fps holds without the budget coarsening the
# wax (--fps prints each level change; none means full detail throughout).
measure fullscreen "$WARMUP" "$lavalamp" --fullscreen --rate 30 --fps --seed 1
fullscreen_fps=$(own_fps fullscreen); fullscreen_cpu=$cpu
fullscreen_level=$(sed -n 's/.*frame budget .*: level \([0-9]*\),.*/\1/p' "$tmp/fullscreen.err" |
    sort -n | tail -n 1)
fullscreen_level=${fullscreen_level:-0}
# Unthrottled fullscreen at 1920x1080, lavalamp against lavalite drawn on the whole screen.
measure lavalite_full_fast "$LAVALITE_WARMUP" env LD_PRELOAD="$shim" "$lavalite" --root --delay 0
lavalite_full_fps=$(swap_fps lavalite_full_fast)
measure full_fast "$WARMUP" "$lavalamp" --fullscreen --delay 0 --fps --seed 1
full_fast_fps=$(own_fps full_fast)
# The desk widget at its medium size (200x400) and 30 fps: what it costs all day.
measure widget "$WARMUP" "$lavalamp" --widget --rate 30 --fps --seed 1
widget_fps=$(own_fps widget); widget_cpu=$cpu
# 4K: a 3840x2160 screen of its own, fullscreen unthrottled and at the 30 fps cap.
stop_xvfb
XVFB_SCREEN=3840x2160x24
start_xvfb
measure uhd_fast "$WARMUP" "$lavalamp" --fullscreen --delay 0 --fps --seed 1
uhd_fast_fps=$(own_fps uhd_fast)
measure uhd_capped "$WARMUP" "$lavalamp" --fullscreen --rate 30 --fps --seed 1
uhd_capped_fps=$(own_fps uhd_capped); uhd_capped_cpu=$cpu
uhd_level=$(sed -n 's/.*frame budget .*: level \([0-9]*\),.*/\1/p' "$tmp/uhd_capped.err" |
    sort -n | tail -n 1)
uhd_level=${uhd_level:-0}

mkdir -p "$OUT"
{
    echo "program,mode,fps,cpu_percent_of_one_core"
    echo "lavalite,delay 0,$lavalite_fps,$lavalite_fast_cpu"
    echo "lavalamp,delay 0,$lavalamp_fps,$lavalamp_fast_cpu"
    echo "lavalite,default delay,$lavalite_capped_fps,$lavalite_capped_cpu"
    echo "lavalamp,30 fps cap,$lavalamp_capped_fps,$lavalamp_capped_cpu"
    echo "lavalamp box2d 320x480,30 fps cap,$box2d_small_fps,$box2d_small_cpu"
    echo "lavalamp box2d 320x480 plain look,30 fps cap,$box2d_plain_fps,$box2d_plain_cpu"
    echo "lavalamp fullscreen 1920x1080,30 fps cap (budget level up to $fullscreen_level),$fullscreen_fps,$fullscreen_cpu"
    echo "lavalite root 1920x1080,delay 0,$lavalite_full_fps,"
    echo "lavalamp fullscreen 1920x1080,delay 0,$full_fast_fps,"
    echo "lavalamp widget 200x400,30 fps cap,$widget_fps,$widget_cpu"
    echo "lavalamp fullscreen 3840x2160,delay 0,$uhd_fast_fps,"
    echo "lavalamp fullscreen 3840x2160,30 fps cap (budget level up to $uhd_level),$uhd_capped_fps,$uhd_capped_cpu"
} >"$OUT/desktop.csv"
printf '%-24s %-14s %8s %8s\n' program mode fps "cpu %"
tail -n +2 "$OUT/desktop.csv" | awk -F, '{ printf "%-24s %-14s %8s %8s\n", $1, $2, $3, $4 }'
echo "$lavalamp_fps $lavalite_fps $lavalamp_capped_cpu $lavalite_capped_cpu" | awk '{
    if ($2 > 0) printf "unthrottled frame rate, lavalamp / lavalite: %.2f\n", $1 / $2
    if ($4 > 0) printf "capped CPU, lavalamp / lavalite: %.2f\n", $3 / $4 }'
echo "box2d in a 320x480 window at 30 fps: $box2d_small_cpu% of one core (goal: under 5; plain look $box2d_plain_cpu%)"
echo "fullscreen 1920x1080 at 30 fps: $fullscreen_fps fps, frame budget at level $fullscreen_level at most (0: the wax at full detail)"
# The cost goals (issue "a lamp that costs what the scene needs"), each row beside its goal:
# the windowed rows from this run, the headless ones from lavabench's CSVs in $OUT.
csv_value() { sed -n "s/^$2,//p" "$OUT/$1" 2>/dev/null | head -n 1; }
demand_ratio=$(csv_value demand.csv small_over_large)
mesh_ratio=$(awk -F, '$2 == 2 && $1 == 4 { a = $3 } $2 == 2 && $1 == 20 { b = $3 }
    END { if (a > 0) printf "%.2f", b / a }' "$OUT/mesh_blobs.csv" 2>/dev/null)
echo "goals:"
printf '  %-58s %14s  %s\n' "scene" "now" "goal"
printf '  %-58s %13s%%  %s\n' "desk widget 200x400, default lamp, 30 fps: CPU of a core" "$widget_cpu" "at most 3%"
echo "$lavalamp_fps $lavalite_fps $full_fast_fps $lavalite_full_fps" | awk '{
    printf "  %-58s %13.2fx  %s\n", "600x900 window unthrottled, against lavalite", ($2 > 0 ? $1 / $2 : 0), "at least 3x"
    printf "  %-58s %13.2fx  %s\n", "1920x1080 fullscreen unthrottled, against lavalite", ($4 > 0 ? $3 / $4 : 0), "at least 3x" }'
printf '  %-58s %10s fps  %s\n' "3840x2160 fullscreen unthrottled" "$uhd_fast_fps" "at least 60 fps"
printf '  %-58s %13s%%  %s\n' "3840x2160 fullscreen at 30 fps: CPU (budget level $uhd_level)" "$uhd_capped_cpu" "at most 40%, level 0"
printf '  %-58s %14s  %s\n' "headless 200x300 frame over 1920x1080 (demand.csv)" "${demand_ratio:-n/a}" "at most 0.25"
printf '  %-58s %13sx  %s\n' "mesh, 20 blobs out against 4 (mesh_blobs.csv, level 2)" "${mesh_ratio:-n/a}" "5x (linear)"
echo "wrote $OUT/desktop.csv" >&2
