# Graceful failures, headless: a simulation that goes non-finite restarts from its seed; a
# missing theme backend falls back to another; a backend's own refusal is passed on; too old a
# GL is named with both versions; SIGTERM, SIGINT and SIGHUP end a run at once, say so, with
# every image whole; --output into a directory that cannot be written is refused.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
. tests/lib/poll.sh
lavalamp="$BUILD/lavalamp"
fixtures="$(cd "$BUILD/tests/fixtures" && pwd)"
xtool="$BUILD/tests/support/xtool"
tmp=$(mktemp -d)
pid=""
isolate_trap '[ -n "$pid" ] && kill -KILL $pid 2>/dev/null; rm -rf "$tmp"'
fail() { echo "FAIL: $*"; [ -f "$tmp/err" ] && sed 's/^/  lavalamp: /' "$tmp/err"; exit 1; }
abi=$("$lavalamp" --version | sed -n 's/.*backend ABI \([0-9.]*\)).*/\1/p')
# whole FILE: a PNG that decodes to the end (libpng refuses a cut-short one).
whole() { env -u DISPLAY "$xtool" pixels "$1" 0 0 >/dev/null 2>&1; }

# 1. NaN after 500 steps (4.2 simulated s), 30 simulated seconds: logged once, the scene
# restarts each time, the run ends normally; --stats shows each bad second once, then 0 again.
"$lavalamp" --headless --backend non_finite --backend-dir "$fixtures" --set nan_after=500 \
    --size 64x96 --frames 10 --rate 1 --time-scale 3 --stats "$tmp/nan.csv" \
    --output "$tmp/nan.png" 2>"$tmp/err" >/dev/null || fail "exit status $? after a NaN"
whole "$tmp/nan.png" || fail "no image after a NaN"
[ "$(grep -c "produced a non-finite value" "$tmp/err")" -eq 1 ] || fail "the NaN is not logged exactly once"
grep -q "restarting the scene from seed 1" "$tmp/err" || fail "no word of the restart"
grep -q "restarted 6 times" "$tmp/err" || fail "restarts not counted (6 expected in 30 s)"
[ "$(tail -n 1 "$tmp/nan.csv" | cut -d, -f1)" = 30.000 ] || fail "the run did not reach 30 s"
bad=$(awk -F, 'NR > 1 && $12 != 0' "$tmp/nan.csv" | wc -l)
good_after=$(awk -F, 'NR > 1 && $12 != 0 { seen = 1 } seen && $12 == 0' "$tmp/nan.csv" | wc -l)
[ "$bad" -eq 6 ] && [ "$good_after" -ge 20 ] ||
    { cat "$tmp/nan.csv"; fail "stats: $bad non-finite seconds, $good_after finite after the first"; }
echo "non-finite: logged once, 6 restarts, 24 of 30 stats lines finite"

# 2. The theme's backend is missing: the message names it, the paths searched and the ABI; the
# lamp falls back to another backend. Asked for explicitly, it is that one or exit status 2.
printf 'name = "lost";\nbottle = { height = 28.0; radius = [ 5.0 ]; };\nbackend = "nope";\n' \
    >"$tmp/lost.cfg"
"$lavalamp" --headless --theme "$tmp/lost.cfg" --backend-dir "$fixtures" --size 64x96 \
    --output "$tmp/lost.png" 2>"$tmp/err" >/dev/null || fail "no fallback: exit status $?"
for needle in "backend 'nope' not found" "$fixtures/nope.so (absent)" "speaks backend ABI $abi" \
              "theme lost asks for backend 'nope'; using '"; do
    grep -qF -- "$needle" "$tmp/err" || fail "fallback: no '$needle'"
done
whole "$tmp/lost.png" || fail "fallback: no image"
"$lavalamp" --headless --theme "$tmp/lost.cfg" --backend nope --size 64x96 \
    --output "$tmp/lost2.png" 2>"$tmp/err" >/dev/null
[ $? -eq 2 ] || fail "--backend nope did not exit 2"
[ ! -e "$tmp/lost2.png" ] || fail "--backend nope still rendered"
echo "missing backend: fallback, and exit 2 when asked for by name"

# 3. A backend's create refuses a value only it can check: its reason, naming the range.
"$lavalamp" --headless --backend refuses --backend-dir "$fixtures" --set reach=50 \
    --output "$tmp/r.png" 2>"$tmp/err" >/dev/null
[ $? -eq 1 ] || fail "a refused create did not exit 1"
grep -q "backend 'refuses' could not start: reach must be between 0.1 and 5 in this glass" \
    "$tmp/err" || fail "the backend's reason was not passed on"

# 4. A GL context older than 3.3 (Mesa told to offer 3.0): both versions in the message.
MESA_GL_VERSION_OVERRIDE=3.0 "$lavalamp" --headless --size 64x96 --output "$tmp/gl.png" \
    2>"$tmp/err" >/dev/null
[ $? -eq 1 ] || fail "GL 3.0 did not exit 1"
grep -q "OpenGL 3.3 is needed, but this context offers 3.0" "$tmp/err" || fail "GL versions"
[ ! -e "$tmp/gl.png" ] || fail "an image without GL"

# 5. Signals during a numbered run: it ends at once with the shell's status for the signal
# (128 + its number: a script can tell interrupted from done) and says how far it got; every
# image whole, no temporary file left. The aim is 200 ms (a frame in flight is finished); the bound allows for load,
# and in sanitizer builds for LeakSanitizer's scan at exit (about half a second under load).
limit_ms=1000
[ "${SANITIZE:-}" = 1 ] && limit_ms=3000
for sig in TERM INT HUP; do
    mkdir -p "$tmp/$sig"
    "$lavalamp" --headless --size 320x480 --frames 100000 --output "$tmp/$sig/f-%05d.png" \
        2>"$tmp/err" >/dev/null &
    pid=$!
    poll 30 test -e "$tmp/$sig/f-00003.png" || fail "SIG$sig: no frames"
    t0=$(ms_now)
    kill "-$sig" $pid
    wait $pid
    status=$?
    ms=$(( $(ms_now) - t0 ))
    pid=""
    case $sig in TERM) want=143 ;; INT) want=130 ;; HUP) want=129 ;; esac
    [ $status -eq $want ] || fail "exit status $status after SIG$sig ($want expected)"
    grep -q "interrupted by SIG$sig after .* simulated seconds; frames up to .*f-[0-9]*.png were written" \
        "$tmp/err" || fail "SIG$sig: no word of how far the run got"
    [ $ms -le $limit_ms ] || fail "SIG$sig took $ms ms"
    for f in "$tmp/$sig"/*; do
        case $f in *.png) whole "$f" || fail "SIG$sig: $f is not a whole PNG" ;;
                   *) fail "SIG$sig left $f" ;; esac
    done
    echo "SIG$sig: exit $status after $ms ms, $(ls "$tmp/$sig" | wc -l) whole images"
done
# Even a kill without warning never leaves a cut-short image: each is written under a
# temporary name and renamed (the hidden temporary file may stay behind, for the next write
# into the directory to clean once it is an hour old; no image is half there).
mkdir -p "$tmp/kill"
"$lavalamp" --headless --size 1200x1800 --frames 100000 --output "$tmp/kill/f-%05d.png" \
    2>/dev/null >/dev/null &
pid=$!
poll 60 test -e "$tmp/kill/f-00002.png" || fail "SIGKILL: no frames"
kill -KILL $pid; wait $pid 2>/dev/null; pid=""
for f in "$tmp/kill"/*.png; do whole "$f" || fail "SIGKILL: $f is cut short"; done

# 6. --output into a directory that cannot be written (as an unprivileged user: root may
# write anywhere): the reason, status 1, nothing there.
mkdir "$tmp/locked" && chmod 555 "$tmp/locked"
as_user() { "$@"; }
[ "$(id -u)" -eq 0 ] && as_user() { setpriv --reuid=65534 --regid=65534 --clear-groups "$@"; }
chmod 755 "$tmp"
as_user "$lavalamp" --headless --size 64x96 --output "$tmp/locked/x.png" 2>"$tmp/err" >/dev/null
[ $? -eq 1 ] || fail "an unwritable directory did not exit 1"
grep -q "cannot write $tmp/locked/x.png: directory $tmp/locked is not writable" "$tmp/err" ||
    fail "no reason for the unwritable directory"
[ -z "$(ls -A "$tmp/locked")" ] || fail "something was written into the locked directory"
echo "graceful: ok"
