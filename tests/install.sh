# `make install DESTDIR=...` lays out the program, backends, video modules and themes; the
# installed program finds them with no environment set; `make uninstall` removes them all.
set -u
BUILD=${BUILD:-build}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
mk() { make --no-print-directory -s SANITIZE="${SANITIZE:-}" BUILD="$BUILD" DESTDIR="$tmp/root" "$@"; }

mk install >"$tmp/log" 2>&1 || { cat "$tmp/log"; fail "make install"; }
prefix="$tmp/root/usr/local"
for f in bin/lavalamp lib/lavalamp/video/osmesa.so lib/lavalamp/video/sdl.so \
         lib/lavalamp/backends/particles.so share/lavalamp/themes/astro.cfg; do
    [ -f "$prefix/$f" ] || fail "$f not installed"
done
for t in themes/*.cfg; do
    [ -f "$prefix/share/lavalamp/themes/$(basename "$t")" ] || fail "$t not installed"
done

# Only installed files: no user or system theme directories, no backend path.
export XDG_CONFIG_HOME="$tmp/config" XDG_DATA_DIRS="$tmp/none" HOME="$tmp/home"
unset LAVALAMP_BACKEND_PATH
"$prefix/bin/lavalamp" --list-themes >"$tmp/themes" 2>&1 || { cat "$tmp/themes"; fail "--list-themes"; }
grep -q "$prefix/share/lavalamp/themes/astro.cfg" "$tmp/themes" || { cat "$tmp/themes"; fail "installed themes not found"; }
grep -qF "$(pwd)/themes/" "$tmp/themes" && fail "the installed program looked into the source tree"
"$prefix/bin/lavalamp" --headless --size 120x180 --output "$tmp/frame.png" >"$tmp/run" 2>&1 \
    || { cat "$tmp/run"; fail "the installed program did not render"; }
[ -s "$tmp/frame.png" ] || fail "no frame"

mk uninstall >"$tmp/log" 2>&1 || { cat "$tmp/log"; fail "make uninstall"; }
left=$(find "$tmp/root" -type f | head -5)
[ -z "$left" ] || fail "uninstall left: $left"
echo "install: ok"
