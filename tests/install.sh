# `make install DESTDIR=...` lays out the program (and a link to it as the xscreensaver
# hack), backends, video modules, themes, the xscreensaver settings page, both desktop
# entries, the icon at eight sizes, the AppStream metadata and the manual page; the installed program (from either place) finds its files with no environment set
# and renders a frame; `make uninstall` removes every file it installed.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
tmp=$(mktemp -d)
isolate_trap 'rm -rf "$tmp"'
fail() { echo "FAIL: $*"; exit 1; }
mk() { make --no-print-directory -s SANITIZE="${SANITIZE:-}" BUILD="$BUILD" DESTDIR="$tmp/root" "$@"; }

mk install >"$tmp/log" 2>&1 || { cat "$tmp/log"; fail "make install"; }
prefix="$tmp/root/usr/local"
expected="bin/lavalamp
lib/lavalamp/video/osmesa.so lib/lavalamp/video/sdl.so lib/lavalamp/video/egl.so
share/xscreensaver/config/lavalamp.xml share/applications/lavalamp.desktop
share/applications/screensavers/lavalamp.desktop share/man/man6/lavalamp.6
share/metainfo/io.github.lavalamp.metainfo.xml"
for n in 16 22 24 32 48 64 128 256; do
    expected="$expected share/icons/hicolor/${n}x$n/apps/lavalamp.png"
done
for b in backends/*/; do expected="$expected lib/lavalamp/backends/$(basename "$b").so"; done
for t in themes/*.cfg; do expected="$expected share/lavalamp/themes/$(basename "$t")"; done
for f in $expected; do
    [ -f "$prefix/$f" ] || fail "$f not installed"
done
# Nothing else: the list above is the whole install.
echo "$expected" | tr ' ' '\n' | sed '/^$/d' | sort >"$tmp/want"
(cd "$prefix" && find . -type f | sed 's|^\./||' | sort) >"$tmp/got"
cmp -s "$tmp/want" "$tmp/got" || { diff "$tmp/want" "$tmp/got"; fail "make install put other files"; }
# The hack is the same program: a relative link to it, not a second copy.
[ -L "$prefix/libexec/xscreensaver/lavalamp" ] || fail "the hack is not a link"
[ "$(readlink "$prefix/libexec/xscreensaver/lavalamp")" = ../../bin/lavalamp ] ||
    fail "the hack links to $(readlink "$prefix/libexec/xscreensaver/lavalamp")"
[ -x "$prefix/libexec/xscreensaver/lavalamp" ] || fail "the hack is not executable"
grep -q "^Exec=/usr/local/libexec/xscreensaver/lavalamp --root$" \
    "$prefix/share/applications/screensavers/lavalamp.desktop" || fail "the screensaver entry's Exec"
grep -q "^Exec=lavalamp --widget$" "$prefix/share/applications/lavalamp.desktop" ||
    fail "the widget entry's Exec"
grep -q '<screensaver name="lavalamp"' "$prefix/share/xscreensaver/config/lavalamp.xml" ||
    fail "the settings page"

# Only installed files (tests/lib/isolate.sh leaves no user or system theme directory and no
# backend path); both copies of the program (the daemon runs the libexec one).
for program in bin/lavalamp libexec/xscreensaver/lavalamp; do
    "$prefix/$program" --list-themes >"$tmp/themes" 2>&1 || { cat "$tmp/themes"; fail "$program --list-themes"; }
    grep -q "$prefix/share/lavalamp/themes/astro.cfg" "$tmp/themes" || { cat "$tmp/themes"; fail "$program: installed themes not found"; }
    grep -qF "$(pwd)/themes/" "$tmp/themes" && fail "$program looked into the source tree"
    rm -f "$tmp/frame.png"
    "$prefix/$program" --headless --size 120x180 --output "$tmp/frame.png" >"$tmp/run" 2>&1 \
        || { cat "$tmp/run"; fail "$program did not render"; }
    [ -s "$tmp/frame.png" ] || fail "$program: no frame"
    "$prefix/$program" --list-backends >"$tmp/backends" 2>&1 || fail "$program --list-backends"
    grep -q "$prefix/lib/lavalamp/backends/particles.so" "$tmp/backends" ||
        { cat "$tmp/backends"; fail "$program: installed backends not found"; }
done

mk uninstall >"$tmp/log" 2>&1 || { cat "$tmp/log"; fail "make uninstall"; }
left=$(find "$tmp/root" ! -type d | head -5)
[ -z "$left" ] || fail "uninstall left: $left"
echo "install: ok ($(echo "$expected" | wc -w) files)"
