# Headless on EGL (surfaceless), the path for a Mesa without OSMesa (25.1 on): the same
# images as OSMesa's to within 2 levels of 255 in any channel, in each look; with the OSMesa
# module unusable a headless run goes on through EGL by itself; a bad LAVALAMP_HEADLESS_GL
# is named.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
lavalamp="$BUILD/lavalamp"
xtool="$BUILD/tests/support/xtool"
tmp=$(mktemp -d)
osmesa="$BUILD/video/osmesa.so"
osmesa_mode=$(stat -c %a "$osmesa")
isolate_trap 'chmod "$osmesa_mode" "$osmesa"; rm -rf "$tmp"'
fail() { echo "FAIL: $*"; [ -f "$tmp/err" ] && sed 's/^/  lavalamp: /' "$tmp/err"; exit 1; }
frame() {  # GL LOOK OUT
    LAVALAMP_HEADLESS_GL=$1 "$lavalamp" --headless --size 300x450 --seed 1 --frames 30 \
        --look "$2" --output "$3" >/dev/null 2>"$tmp/err" || fail "$1 $2: status $?"
}
for look in plain lit full; do
    frame osmesa "$look" "$tmp/osmesa-$look.png"
    frame egl "$look" "$tmp/egl-$look.png"
    far=$("$xtool" diff "$tmp/osmesa-$look.png" "$tmp/egl-$look.png" 2)
    any=$("$xtool" diff "$tmp/osmesa-$look.png" "$tmp/egl-$look.png" 0)
    [ "$far" -eq 0 ] || fail "$look: $far pixels differ by more than 2 between OSMesa and EGL"
    echo "$look: EGL and OSMesa differ in $any of 135000 pixels, none by more than 2"
done
# OSMesa unusable (here refused: writable by others; on Mesa 25.1, absent): EGL, unasked.
chmod 0666 "$osmesa"
"$lavalamp" --headless --size 64x96 --output "$tmp/fallback.png" >/dev/null 2>"$tmp/err"
status=$?
chmod "$osmesa_mode" "$osmesa"
[ $status -eq 0 ] || fail "no OSMesa: status $status, not EGL"
"$xtool" pixels "$tmp/fallback.png" 32 48 >/dev/null || fail "no OSMesa: no image"
[ ! -s "$tmp/err" ] || fail "no OSMesa: something was said though EGL worked"
LAVALAMP_HEADLESS_GL=vulkan "$lavalamp" --headless --size 64x96 --output "$tmp/x.png" \
    >/dev/null 2>"$tmp/err"
[ $? -eq 1 ] || fail "LAVALAMP_HEADLESS_GL=vulkan: status $?"
grep -q "LAVALAMP_HEADLESS_GL=vulkan: expected osmesa or egl" "$tmp/err" || fail "no word of it"
echo "egl: ok"
