# The SDL window path under a private Xvfb: the default lamp opens, draws frames, honours
# --frames and --fps, and quits cleanly; without a display it says how to go headless.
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
echo "window: ok"
