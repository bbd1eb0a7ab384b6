# The shipped desktop files agree with the program and validate (AppStream, desktop
# entries); the licence is MIT wherever it is stated; the icon shows the lamp at each size;
# the manual page documents every option --help lists (and renders cleanly where man is
# installed); the xscreensaver settings page offers every shipped theme and backend, and the
# options it can write all run together.
set -u
BUILD=${BUILD:-build}
. tests/lib/isolate.sh
lavalamp="$BUILD/lavalamp"
tmp=$(mktemp -d)
isolate_trap 'rm -rf "$tmp"'
fail() { echo "FAIL: $*"; exit 1; }
page=packaging/lavalamp.6
xml=packaging/xscreensaver/lavalamp.xml

"$lavalamp" --help >"$tmp/help" || fail "--help"
options=$(grep -o -- '--[a-z][a-z-]*' "$tmp/help" | sort -u)
[ "$(echo "$options" | wc -l)" -ge 30 ] || fail "--help lists too few options"
for o in $options; do
    grep -qF -- "$(echo "$o" | sed 's/-/\\-/g')" "$page" || fail "$page does not document $o"
done
for key in "^.B P$" "^.B R$" "^.B F$" "^.B T$" "^.B B$" "^.B M$" "XSCREENSAVER_WINDOW" \
           "LAVALAMP_BACKEND_PATH" "widget.cfg" "XDG_CONFIG_HOME"; do
    grep -q -- "$key" "$page" || fail "$page does not mention $key"
done
if command -v man >/dev/null 2>&1; then
    MANWIDTH=80 man --warnings -l "$page" >"$tmp/man" 2>"$tmp/warnings" || fail "man -l $page"
    [ ! -s "$tmp/warnings" ] || { cat "$tmp/warnings"; fail "man reports problems in $page"; }
    grep -q "window-id ID" "$tmp/man" || fail "the rendered page lacks --window-id"
else
    echo "man is not installed: the page's rendering was not checked"
fi

# Software centres and menus: the AppStream metadata and both desktop entries validate with
# Debian's own tools, the licence is MIT everywhere it is stated, and the icon is named.
appstreamcli validate --no-net --pedantic packaging/lavalamp.metainfo.xml >"$tmp/as" 2>&1 ||
    { cat "$tmp/as"; fail "appstreamcli: packaging/lavalamp.metainfo.xml"; }
sed 's|@LIBEXECDIR@|/usr/libexec|g' packaging/lavalamp-screensaver.desktop >"$tmp/saver.desktop"
for d in packaging/lavalamp.desktop "$tmp/saver.desktop"; do
    desktop-file-validate "$d" >"$tmp/dv" 2>&1 || { cat "$tmp/dv"; fail "desktop-file-validate $d"; }
    grep -q "^Icon=lavalamp$" "$d" || fail "$d names no icon"
done
grep -q "^MIT License$" LICENSE || fail "LICENSE is not the MIT licence"
grep -q "^License: Expat$" packaging/debian/copyright || fail "debian/copyright: not Expat (MIT)"
grep -q "<project_license>MIT</project_license>" packaging/lavalamp.metainfo.xml ||
    fail "the AppStream metadata does not say MIT"
# The icon at each size is that size, and from 48 px up shows wax (red-orange: red's high
# nibble c-f, blue's 0-7) in the middle of the glass, where the liquid is pale yellow.
xtool="$BUILD/tests/support/xtool"
for n in 16 22 24 32 48 64 128 256; do
    icon="$BUILD/icons/$n.png"
    "$xtool" pixels "$icon" $((n - 1)) $((n - 1)) >/dev/null 2>&1 &&
        ! "$xtool" pixels "$icon" $n 0 >/dev/null 2>&1 || fail "icon $icon is not ${n}x$n"
    [ "$n" -lt 48 ] && continue
    coords=""
    for y in $(seq $((n * 3 / 10)) $((n * 3 / 4))); do
        coords="$coords $((n * 2 / 5)) $y $((n / 2)) $y $((n * 3 / 5)) $y"
    done
    # shellcheck disable=SC2086
    wax=$("$xtool" pixels "$icon" $coords | grep -Ec '^#[c-f][0-9a-f]{3}[0-7][0-9a-f]$')
    [ "$wax" -ge $(( $(echo $coords | wc -w) / 2 / 50 )) ] ||
        fail "icon $icon: $wax wax pixels in the middle of the glass"
done

for t in themes/*.cfg; do
    name=$(basename "$t" .cfg)
    [ "$name" = astro ] && { grep -q '<option id="astro" ' "$xml" || fail "no default theme"; continue; }
    grep -qF "arg-set=\"--theme $name\"" "$xml" || fail "$xml does not offer the theme $name"
done
for b in backends/*/; do
    name=$(basename "$b")
    grep -qF "arg-set=\"--backend $name\"" "$xml" || fail "$xml does not offer the backend $name"
done
grep -q '<screensaver name="lavalamp" ' "$xml" && grep -q '<command arg="--root"/>' "$xml" ||
    fail "$xml: not a GL hack run with --root"
# Every option the page can write, with its default or one of its values, in one run.
args=$(sed -n 's/.*arg="\(--[a-z-]*\) %".*/\1/p' "$xml" | while read -r o; do
    case $o in --delay) echo "$o 20000";; --time-scale) echo "$o 2";; *) echo "$o 10";; esac
done; sed -n 's/.*arg-set="\([^"]*\)".*/\1/p' "$xml" | grep -v -e '--theme' -e '--backend' \
    -e '--quality')
# shellcheck disable=SC2086
"$lavalamp" --headless --size 64x96 --output "$tmp/x.png" $args --theme jet --backend box2d \
    --quality low >"$tmp/run" 2>&1 || { cat "$tmp/run"; fail "the settings page's options do not run: $args"; }
for q in low medium high ultra; do
    grep -qF "arg-set=\"--quality $q\"" "$xml" || fail "$xml: no quality $q"
done
echo "packaging: ok ($(echo "$options" | wc -l) options documented)"
