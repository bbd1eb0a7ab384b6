# What a hostile or unlucky setup does to a headless run: special files where files are
# expected, a theme too big to parse, --stats aimed at the theme or a full disk, closed
# standard descriptors and pipes, a signal mid-run, a module anyone could have replaced,
# relative backend paths. Each must end promptly with a message, never hang or lie.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
. tests/lib/poll.sh
lavalamp="$BUILD/lavalamp"
tmp=$(mktemp -d)
pid=""
video="$BUILD/video/osmesa.so"
video_mode=$(stat -c %a "$video")
isolate_trap '[ -n "$pid" ] && kill -KILL $pid 2>/dev/null; chmod "$video_mode" "$video"; rm -rf "$tmp"'
fail() { echo "FAIL: $*"; [ -f "$tmp/err" ] && sed 's/^/  lavalamp: /' "$tmp/err"; exit 1; }
# has TEXT: the last run's standard error says it.
has() { grep -qF -- "$1" "$tmp/err" || fail "no '$1'"; }
small="--headless --size 64x96"

# 1. A FIFO as the theme or the --stats file: open() would wait for a writer forever, deaf
# to SIGTERM. Refused at once (timeout is only the guard against a hang: status 124).
mkfifo "$tmp/fifo"
timeout 20 "$lavalamp" $small --theme "$tmp/fifo" --output "$tmp/a.png" 2>"$tmp/err"
[ $? -eq 1 ] || fail "a FIFO theme: status $? (124: it hung)"
has "$tmp/fifo: not a regular file"
timeout 20 "$lavalamp" $small --stats "$tmp/fifo" --output "$tmp/a.png" 2>"$tmp/err"
[ $? -eq 1 ] || fail "a FIFO --stats: status $?"
has "--stats: cannot write $tmp/fifo: not a regular file"
echo "FIFO theme and --stats: refused at once"

# 2. A FIFO renamed over the running theme: the reload is refused, the lamp goes on drawing,
# and SIGTERM still ends it.
cp themes/astro.cfg "$tmp/lamp.cfg"
mkdir "$tmp/frames"
"$lavalamp" $small --theme "$tmp/lamp.cfg" --frames 100000 --output "$tmp/frames/f-%05d.png" \
    2>"$tmp/err" >/dev/null &
pid=$!
poll 30 test -e "$tmp/frames/f-00002.png" || fail "no frames"
mkfifo "$tmp/new-fifo"
mv "$tmp/new-fifo" "$tmp/lamp.cfg"
frames_at_least() { [ "$(ls "$tmp/frames" | wc -l)" -ge "$1" ]; }
poll 30 frames_at_least $(( $(ls "$tmp/frames" | wc -l) + 5 )) ||
    fail "the lamp stopped drawing once a FIFO replaced its theme"
kill -TERM $pid
pid_gone 5 $pid || fail "SIGTERM did not end a lamp whose theme is a FIFO"
wait $pid; status=$?; pid=""
[ $status -eq 143 ] || fail "status $status after SIGTERM (143 expected)"
has "$tmp/lamp.cfg: not a regular file"
echo "FIFO over the running theme: reload refused, frames go on, SIGTERM ends it"

# 3. 50,000 settings in half a megabyte: libconfig would take a minute (its member lookup is
# linear); refused by the pre-check before libconfig sees it, and listing themes does not
# stall on it either.
awk 'BEGIN { print "name = \"big\";"; for (i = 0; i < 50000; i++) print "k" i " = 1;" }' \
    >"$tmp/big.cfg"
timeout 20 "$lavalamp" $small --theme "$tmp/big.cfg" --output "$tmp/a.png" 2>"$tmp/err"
[ $? -eq 1 ] || fail "a 50,000-setting theme: status $? (124: it took over 20 s)"
has "big.cfg:4097: more than 4096 settings and values: too many for a theme"
mkdir -p "$XDG_CONFIG_HOME/lavalamp/themes"
cp "$tmp/big.cfg" "$XDG_CONFIG_HOME/lavalamp/themes/big.cfg"
timeout 20 "$lavalamp" --list-themes >"$tmp/out" 2>"$tmp/err"
[ $? -eq 0 ] || fail "--list-themes with a huge theme about: status $?"
grep -q "^astro " "$tmp/out" || fail "--list-themes lost the other themes"
rm "$XDG_CONFIG_HOME/lavalamp/themes/big.cfg"
echo "huge theme: refused in the pre-check"

# 4. --stats naming the theme being shown would empty it: refused, the theme intact.
cp themes/astro.cfg "$tmp/mine.cfg"
"$lavalamp" $small --theme "$tmp/mine.cfg" --stats "$tmp/mine.cfg" --output "$tmp/a.png" \
    2>"$tmp/err" >/dev/null
[ $? -eq 1 ] || fail "--stats over the theme: status $?"
has "--stats $tmp/mine.cfg: that is the theme being shown; not overwritten"
cmp -s themes/astro.cfg "$tmp/mine.cfg" || fail "the theme was changed"
echo "--stats over the theme: refused, theme intact"

# 5. Write errors are failures: --stats to a full disk ("-" is standard output, here
# /dev/full), a listing into a pipe whose reader has gone (not killed by SIGPIPE: 141).
"$lavalamp" $small --frames 2 --rate 1 --stats - --output "$tmp/a.png" >/dev/full 2>"$tmp/err"
[ $? -eq 1 ] || fail "--stats to a full disk: status $?"
has "--stats -: cannot write: No space left on device"
"$lavalamp" $small --frames 3 --rate 1 --stats - --output "$tmp/a.png" >"$tmp/out" 2>"$tmp/err" ||
    fail "--stats -: status $?"
[ "$(wc -l <"$tmp/out")" -eq 4 ] && ! grep -v '^[0-9t]' "$tmp/out" ||
    { cat "$tmp/out"; fail "--stats - mixed other lines into its CSV"; }
{ sleep 1; "$lavalamp" --list-themes 2>"$tmp/err"; echo $? >"$tmp/status"; } | true
[ "$(cat "$tmp/status")" = 1 ] || fail "a listing into a closed pipe: status $(cat "$tmp/status")"
has "cannot write to standard output: Broken pipe"
echo "full disk and closed pipe: status 1 with a message"

# 6. Standard output and error closed: the CSV is the next file opened, and would have
# taken descriptor 1 and the closing "wrote ..." line.
"$lavalamp" $small --frames 3 --rate 1 --stats "$tmp/closed.csv" --output "$tmp/a.png" \
    >&- 2>&-
[ $? -eq 0 ] || fail "closed descriptors: status $?"
bad=$(awk -F, 'NR > 1 && $1 !~ /^[0-9.]+$/' "$tmp/closed.csv" | wc -l)
[ "$bad" -eq 0 ] || { cat "$tmp/closed.csv"; fail "$bad foreign lines in --stats"; }
echo "closed stdout and stderr: --stats holds its lines only"

# 7. SIGTERM mid-run: said, status 143, and no final image of a run cut short (1000
# simulated seconds, one image at the end, take far longer than the second given).
echo old >"$tmp/final.png"
"$lavalamp" $small --frames 1000 --rate 1 --output "$tmp/final.png" 2>"$tmp/err" >/dev/null &
pid=$!
sleep 1
kill -TERM $pid
pid_gone 5 $pid || fail "still running 5 s after SIGTERM"
wait $pid; status=$?; pid=""
[ $status -eq 143 ] || fail "status $status after SIGTERM mid-run (143 expected)"
has "interrupted by SIGTERM after"
has "of 1000.00 simulated seconds; no image was written"
[ "$(cat "$tmp/final.png")" = old ] || fail "the final image of an unfinished run was written"
echo "SIGTERM mid-run: status 143, said, no final image"

# 8. A missing output directory is found before the first frame, not after the last.
timeout 20 "$lavalamp" $small --frames 100000 --output "$tmp/nowhere/f-%05d.png" 2>"$tmp/err"
[ $? -eq 1 ] || fail "a missing output directory: status $? (124: it rendered on)"
has "cannot write $tmp/nowhere/f-00001.png: directory $tmp/nowhere does not exist"
chmod 0444 "$tmp/final.png"
"$lavalamp" $small --output "$tmp/final.png" 2>"$tmp/err" >/dev/null
[ $? -eq 1 ] || fail "a read-only image: status $?"
has "is read-only (mode 0444); not replaced"
echo "missing directory, read-only image: refused before rendering"

# 9. A video module that others could replace is not loaded, and the message says so
# rather than "not found" (OSMesa alone: with EGL beside it the run would go on there).
chmod 0666 "$video"
LAVALAMP_HEADLESS_GL=osmesa "$lavalamp" $small --output "$tmp/a.png" 2>"$tmp/err" >/dev/null
status=$?
chmod "$video_mode" "$video"
[ $status -eq 1 ] || fail "a group-writable video module: status $status"
has "video module 'osmesa' not found or refused"
has "refused: the file is writable by group or others (mode 0666)"
echo "writable video module: refused"

# 10. Relative entries in LAVALAMP_BACKEND_PATH are skipped, and a word says so.
LAVALAMP_BACKEND_PATH="backends:/nonexistent" "$lavalamp" $small --output "$tmp/a.png" \
    2>"$tmp/err" >/dev/null || fail "a relative backend path: status $?"
has "LAVALAMP_BACKEND_PATH: 'backends' is not an absolute path; skipped"
echo "relative backend path: said"

# 11. Messages: no window without a display says "cannot open a window" once; an argument
# after "--" is not told to start with "--"; 1e-310 is not "not a number".
env -u DISPLAY -u WAYLAND_DISPLAY "$lavalamp" --window 2>"$tmp/err" >/dev/null
[ "$(grep -o "cannot open a window" "$tmp/err" | wc -l)" -eq 1 ] || fail "the window message"
"$lavalamp" --headless -- --size 2>"$tmp/err"
[ $? -eq 2 ] || fail "an argument after --: status $?"
has "--size: unexpected argument after '--'"
# A number too small for a double's full precision (subnormal) is still a number.
"$lavalamp" $small --set grid_cell=1e-310 --output "$tmp/a.png" 2>"$tmp/err" >/dev/null ||
    fail "--set grid_cell=1e-310: status $?"
has "grid_cell 1e-310 cm is outside the surface's 0.05..2 cm; using 0.05 cm"
echo "messages: one 'cannot open a window', arguments after --, a subnormal --set"
echo "hostile: ok"
