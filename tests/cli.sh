# The program end to end, without a display: help, version, listings, and the messages and
# exit statuses for bad options, broken themes and unusable backends.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
lavalamp="$BUILD/lavalamp"
fixtures="$BUILD/tests/fixtures"
tmp=$(mktemp -d)
isolate_trap 'rm -rf "$tmp"'
fail() { echo "FAIL: $*"; exit 1; }

# expect STATUS NEEDLE -- command...: the command exits with STATUS and prints NEEDLE.
expect() {
    status=$1; needle=$2; shift 3
    "$@" >"$tmp/out" 2>&1
    got=$?
    [ "$got" -eq "$status" ] || { cat "$tmp/out"; fail "'$*' exited $got, expected $status"; }
    grep -qF -- "$needle" "$tmp/out" || { cat "$tmp/out"; fail "'$*' did not print '$needle'"; }
}

expect 0 "--list-backends" -- "$lavalamp" --help
for option in --theme --list-themes --backend --set --seed --window --fullscreen --geometry \
              --headless --frames --size --output --fps --time-scale --diagnostics --rate; do
    grep -qF -- "$option" "$tmp/out" || fail "--help does not mention $option"
done
# The ABI the headers define is the one the program reports and the loader quotes.
abi=$(awk '/define LAVA_ABI_MAJOR/ { M = $3 } /define LAVA_ABI_MINOR/ { m = $3 } END { print M "." m }' \
      include/lavalamp/backend.h)
expect 0 "backend ABI $abi" -- "$lavalamp" --version
expect 2 "usage:" -- "$lavalamp" --no-such-option
expect 2 "--size 10x10" -- "$lavalamp" --headless --size 10x10

# Every shipped theme is listed with its file.
"$lavalamp" --list-themes >"$tmp/themes" 2>&1 || fail "--list-themes failed"
for file in themes/*.cfg; do
    grep -qF "$(cd "$(dirname "$file")" && pwd)/$(basename "$file")" "$tmp/themes" \
        || { cat "$tmp/themes"; fail "--list-themes misses $file"; }
done

# A listing that cannot be written (a full disk) fails, and says so.
if [ -w /dev/full ]; then
    for option in --help --version --list-themes --list-backends; do
        "$lavalamp" $option >/dev/full 2>"$tmp/err" && fail "$option to a full disk exited 0"
        grep -qF "cannot write to standard output" "$tmp/err" \
            || { cat "$tmp/err"; fail "$option to a full disk did not say why"; }
    done
fi

# A broken theme: FILE:LINE and a non-zero exit.
printf 'name = "broken";\nbottle = {\n  height = 28.0;\n  radius = [ 4.0 ;\n};\n' >"$tmp/broken.cfg"
expect 1 "$tmp/broken.cfg:4:" -- "$lavalamp" --headless --theme "$tmp/broken.cfg" --output "$tmp/x.png"
[ ! -e "$tmp/x.png" ] || fail "a broken theme still wrote an image"
expect 1 "no-such-theme" -- "$lavalamp" --headless --theme no-such-theme --output "$tmp/x.png"

# Backends: an unknown one names the paths searched; an incompatible one both ABI versions.
expect 2 "$fixtures/nope.so (absent)" -- "$lavalamp" --headless --backend nope --backend-dir "$fixtures"
expect 2 "built for ABI 99.3, this lavalamp speaks ABI $abi" -- \
    "$lavalamp" --headless --backend wrong_abi --backend-dir "$fixtures"
expect 2 "--set balls=1000: balls must be a whole number between 1 and 64, got 1000" -- \
    "$lavalamp" --headless --backend good --backend-dir "$fixtures" --set balls=1000
# -B -D -P set whichever parameter plays that role in the backend: none is a warning, -P out of
# its range is refused with the range, --count is clamped to it.
expect 0 "-B2: backend 'good' has no bond strength parameter (ignored)" -- \
    "$lavalamp" --headless --backend good --backend-dir "$fixtures" -B 2 --size 64x96 --output "$tmp/x.png"
expect 2 "-P100000: blobs must be a whole number between 1 and 32, got 100000" -- \
    "$lavalamp" --headless --backend mesh -P 100000 --size 64x96 --output "$tmp/x.png"
expect 0 "--count 100000: bodies takes 1..1000, using 1000" -- \
    "$lavalamp" --headless --backend box2d --count 100000 --size 64x96 --output "$tmp/x.png"
expect 0 "balls" -- "$lavalamp" --list-backends --backend-dir "$fixtures"
grep -q "1\.\.64" "$tmp/out" || fail "--list-backends does not show the range"
# A file is no backend directory: said at once, not searched in silence.
: >"$tmp/not-a-dir"
expect 2 "--backend-dir $tmp/not-a-dir: not a directory" -- \
    "$lavalamp" --list-backends --backend-dir "$tmp/not-a-dir"

# Output into a directory that does not exist: a message, status 1, nothing written.
expect 1 "$tmp/missing/dir" -- "$lavalamp" --headless --backend good --backend-dir "$fixtures" \
    --size 64x96 --output "$tmp/missing/dir/x.png"

# A numbered sequence and the stats file.
"$lavalamp" --headless --backend good --backend-dir "$fixtures" --size 64x96 --frames 3 \
    --output "$tmp/seq-%02d.png" --rate 2 --stats "$tmp/stats.csv" >"$tmp/out" 2>&1 \
    || { cat "$tmp/out"; fail "sequence run failed"; }
for i in 01 02 03; do [ -s "$tmp/seq-$i.png" ] || fail "seq-$i.png missing"; done
[ ! -e "$tmp/seq-04.png" ] || fail "one frame too many"
[ "$(wc -l <"$tmp/stats.csv")" -eq 2 ] || { cat "$tmp/stats.csv"; fail "1.5 simulated seconds should give a header and one stats line"; }
head -1 "$tmp/stats.csv" | grep -q "^time,blobs,splits,merges" || fail "stats header"
ls "$tmp" | grep -q '\.tmp' && fail "a temporary image was left behind"

# --theme random: any theme found, the user's own too, chosen by the seed (16 seeds reach
# the user's theme and at least five others); the same seed, the same theme.
mkdir -p "$XDG_CONFIG_HOME/lavalamp/themes"
sed 's/^name = .*/name = "mine";/' themes/astro.cfg >"$XDG_CONFIG_HOME/lavalamp/themes/mine.cfg"
picked() {
    "$lavalamp" --headless --theme random --seed "$1" --size 16x24 --diagnostics \
        --output "$tmp/r.png" 2>&1 | sed -n 's/^lavalamp: theme \([a-z-]*\) .*/\1/p'
}
for seed in $(seq 1 16); do picked "$seed"; done | sort | uniq -c >"$tmp/picks"
grep -q " mine$" "$tmp/picks" || { cat "$tmp/picks"; fail "--theme random never picked the user's theme"; }
[ "$(wc -l <"$tmp/picks")" -ge 6 ] || { cat "$tmp/picks"; fail "--theme random picks too few themes"; }
[ "$(picked 5)" = "$(picked 5)" ] || fail "--theme random: one seed, two themes"
rm "$XDG_CONFIG_HOME/lavalamp/themes/mine.cfg"

# The ray tracer, through the program: a numbered sequence traces each frame written, and
# says how long each took; headless only.
expect 0 "ray traced 40x60 at 16 samples" -- "$lavalamp" --headless --look raytrace --samples 16 \
    --size 40x60 --frames 3 --rate 30 --fps --output "$tmp/trace-%d.png"
for f in 1 2 3; do
    [ -s "$tmp/trace-$f.png" ] || fail "--look raytrace did not write trace-$f.png"
done
[ "$(grep -c "ray traced" "$tmp/out")" -eq 3 ] || { cat "$tmp/out"; fail "three frames, not three traced"; }
# Its pool, low in the glass, is wax-red (red well over green), the corner the room.
pool=$("$BUILD/tests/support/xtool" pixels "$tmp/trace-3.png" 20 34 | tr -d '#')
red=$((0x$(echo "$pool" | cut -c1-2))) green=$((0x$(echo "$pool" | cut -c3-4)))
[ "$red" -gt 80 ] && [ "$red" -gt $((2 * green)) ] || fail "the traced pool is #$pool, not wax"
[ "$("$BUILD/tests/support/xtool" pixels "$tmp/trace-3.png" 2 2)" = "#101018" ] \
    || fail "the traced room is not the theme's background"
expect 2 "headless only" -- "$lavalamp" --look raytrace --window
# It opens no GL: a GL module that cannot be had stops a headless run, not a traced one.
expect 1 "expected osmesa or egl" -- env LAVALAMP_HEADLESS_GL=none "$lavalamp" --headless \
    --size 40x60 --output "$tmp/gl.png"
expect 0 "wrote $tmp/nogl.png" -- env LAVALAMP_HEADLESS_GL=none "$lavalamp" --headless \
    --look raytrace --samples 1 --size 40x60 --output "$tmp/nogl.png"
echo "cli: ok"
