# The SDL window path under a private Xvfb: the default lamp opens, draws frames, honours
# --frames and --fps, takes a fresh seed each run, fits the screen, and quits cleanly;
# without a display it says how to go headless.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
. tests/lib/xvfb.sh
lavalamp="$BUILD/lavalamp"
out=$(mktemp -d)
isolate_trap 'stop_xvfb; rm -rf "$out"'

# No display at all: a clear message and exit status 1.
if env -u DISPLAY -u WAYLAND_DISPLAY "$lavalamp" --window --frames 1 2>"$out/err"; then
    echo "expected a failure without a display"; exit 1
fi
grep -q -- "--headless" "$out/err" || { echo "no hint about --headless:"; cat "$out/err"; exit 1; }

start_xvfb
"$lavalamp" --window --geometry 300x450 --frames 20 --rate 200 --fps 2>"$out/fps" \
    || { echo "window run failed:"; cat "$out/fps"; exit 1; }
grep -Eq "frames 20 .*fps [0-9.]+ .*mean [0-9.]+ ms, 99th percentile [0-9.]+ ms" "$out/fps" \
    || { echo "no frame statistics:"; cat "$out/fps"; exit 1; }
# ... and where a frame's drawing went, stage by stage, on the frames it timed (one in 16):
# every stage named, the wax's and the present's time taken (a window has something to show).
stages=$(grep "render stages, ms a frame over 1 timed frames" "$out/fps") \
    || { echo "no render stages:"; cat "$out/fps"; exit 1; }
for stage in lamp "cache copy" light wax glass effects overlay "copy out" present; do
    echo "$stages" | grep -Eq "  $stage [0-9]+\.[0-9]{2}" \
        || { echo "no '$stage' stage: $stages"; exit 1; }
done
echo "$stages" | awk '{ for (i = 1; i < NF; i++) if ($i == "wax" || $i == "present") n += ($(i + 1) > 0) }
    END { exit n == 2 ? 0 : 1 }' || { echo "the wax or the present took no time: $stages"; exit 1; }

# Without --seed a lamp on screen is a new show each run, its seed printed so it can be
# replayed; --seed is kept; headless stays seed 1.
seed_of() { sed -n 's/.*  seed \([0-9]*\)$/\1/p' "$1"; }
"$lavalamp" --window --geometry 100x150 --frames 2 --fps 2>"$out/s1" || { cat "$out/s1"; exit 1; }
"$lavalamp" --window --geometry 100x150 --frames 2 --fps 2>"$out/s2" || { cat "$out/s2"; exit 1; }
"$lavalamp" --window --geometry 100x150 --frames 2 --fps --seed 77 2>"$out/s3" || exit 1
"$lavalamp" --headless --size 64x96 --fps --output "$out/h.png" 2>"$out/s4" >/dev/null || exit 1
a=$(seed_of "$out/s1"); b=$(seed_of "$out/s2")
[ -n "$a" ] && [ -n "$b" ] && [ "$a" != "$b" ] ||
    { cat "$out/s1" "$out/s2"; echo "two runs without --seed: seeds '$a' and '$b'"; exit 1; }
[ "$(seed_of "$out/s3")" = 77 ] || { cat "$out/s3"; echo "--seed 77 not kept"; exit 1; }
[ "$(seed_of "$out/s4")" = 1 ] || { cat "$out/s4"; echo "headless is not seed 1"; exit 1; }
echo "seeds: $a and $b without --seed, 77 with it, 1 headless"

# A window starts with the wax already flowing (run ahead, at most a second's work), unless
# asked for cold; the physics it ran ahead is said with --fps.
warm=$(sed -n 's/.*warm start: \([0-9.]*\) simulated seconds run ahead in \([0-9.]*\) s.*/\1 \2/p' "$out/s1")
[ -n "$warm" ] || { cat "$out/s1"; echo "no warm start said"; exit 1; }
echo "$warm" | awk '{ exit !($1 >= 5 && $2 <= 1.5) }' ||
    { echo "warm start '$warm' (simulated s, wall s): expected at least 5 s within a second"; exit 1; }
"$lavalamp" --window --geometry 100x150 --frames 2 --fps --start cold 2>"$out/cold" || exit 1
! grep -q "warm start" "$out/cold" || { cat "$out/cold"; echo "--start cold ran ahead"; exit 1; }
echo "warm start: $warm (simulated s, wall s); --start cold none"

# SIGTERM ends a window run promptly and cleanly.
"$lavalamp" --window --geometry 200x300 2>"$out/term" &
pid=$!
sleep 3
kill -TERM $pid
i=0
while kill -0 $pid 2>/dev/null; do
    i=$((i + 1)); [ $i -gt 50 ] && { echo "still running 5 s after SIGTERM"; kill -9 $pid; exit 1; }
    sleep 0.1
done
wait $pid || { echo "exit status $? after SIGTERM:"; cat "$out/term"; exit 1; }
# The first window, asked for with no size, fits the screen it opens on (600x900 would put
# the title bar off a 1366x768 laptop's top): at most 90% of it, the lamp's shape kept.
# --fullscreen covers the screen even with no window manager to ask (Xvfb has none).
. tests/lib/poll.sh
size_of() {
    info=$(xwininfo -name lavalamp 2>/dev/null) || return 1
    echo "$info" | grep -q IsViewable || return 1
    w=$(echo "$info" | sed -n 's/.*Width: *//p'); h=$(echo "$info" | sed -n 's/.*Height: *//p')
}
for mode in --window --fullscreen; do
    "$lavalamp" $mode 2>"$out/err" &
    pid=$!
    poll 20 size_of || { kill $pid; echo "$mode: no window"; cat "$out/err"; exit 1; }
    kill -TERM $pid; wait $pid
    case $mode in
    --window)
        [ "$h" -le 691 ] && [ "$h" -ge 600 ] && [ $(( w * 3 )) -ge $(( h * 2 - 3 )) ] &&
            [ $(( w * 3 )) -le $(( h * 2 + 3 )) ] ||
            { echo "the first window on a 1024x768 screen is ${w}x$h"; exit 1; } ;;
    --fullscreen)
        [ "$w" = 1024 ] && [ "$h" = 768 ] ||
            { echo "--fullscreen without a window manager is ${w}x$h, not 1024x768"; exit 1; } ;;
    esac
    echo "$mode on a 1024x768 screen: ${w}x$h"
done
# Leaving fullscreen (F) gives the first window's size back, not a screen-sized one.
"$lavalamp" --fullscreen 2>"$out/err" &
pid=$!
poll 20 size_of || { kill $pid; echo "--fullscreen: no window"; exit 1; }
win=$(xwininfo -name lavalamp | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
"$BUILD/tests/support/xtool" key "$win" f || { kill $pid; echo "xtool key f"; exit 1; }
windowed() { size_of && [ "$w" = 460 ] && [ "$h" = 691 ]; }
poll 10 windowed || { kill $pid; echo "after F the window is ${w}x$h, not 460x691"; exit 1; }
kill -TERM $pid; wait $pid
echo "F out of --fullscreen: ${w}x$h"
echo "window: ok"
