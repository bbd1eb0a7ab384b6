# Theme reload: a long headless run and a window, each on a theme file that is then edited.
# A broken edit prints FILE:LINE and the lamp goes on with the theme it had; a good edit (saved
# in place, or written elsewhere and renamed over it as editors do) shows at once.
. tests/lib/xtest.sh
export XVFB_LOG="$tmp/xvfb.log"

# theme FILE NAME BACKGROUND: a small lamp with that name and background colour (one write).
theme() {
    printf 'name = "%s";\nbottle = { height = 28.0; radius = [ 5.0 ]; };\ncolours = { background = "%s"; };\nbackend = "particles";\n' \
        "$2" "$3" >"$1"
}
broken() { printf 'name = "oops";\nbottle = {\n  height = 28.0;\n  radius = [ 5.0 ;\n};\n' >"$1"; }
# newest DIR: the last image of a numbered headless run.
newest() { ls "$1" | grep '\.png$' | sort | tail -n 1; }
corner_is() {   # corner_is PNG COLOUR
    [ "$("$xtool" pixels "$1" 0 0 2>/dev/null)" = "$2" ]
}
newest_corner_is() { f=$(newest "$tmp/frames"); [ -n "$f" ] && corner_is "$tmp/frames/$f" "$1"; }
said() { grep -qF -- "$1" "$tmp/err"; }
alive() { kill -0 "$lamp" 2>/dev/null || fail "$1: lavalamp is gone"; }

# 1. Headless, a numbered run that goes on until stopped.
mkdir "$tmp/frames" "$tmp/themes"
t="$tmp/themes/edited.cfg"
theme "$t" first "#102030"
"$lavalamp" --headless --theme "$t" --size 48x72 --frames 1000000 \
    --output "$tmp/frames/f-%07d.png" 2>"$tmp/err" >/dev/null &
lamp=$!; pids="$pids $lamp"
poll 20 newest_corner_is "#102030" || fail "headless: no frames with the first theme"
broken "$t"
poll 10 said "$t:4:" || fail "headless: a broken edit gave no FILE:LINE"
said "keeps the theme it had" || fail "headless: no word that the old theme stays"
sleep 0.5
alive "headless after a broken edit"
newest_corner_is "#102030" || fail "headless: the old theme did not stay"
theme "$tmp/themes/.new" second "#306090"
mv "$tmp/themes/.new" "$t"
poll 10 said "theme second ($t)" || fail "headless: a good edit was not loaded"
poll 10 newest_corner_is "#306090" || fail "headless: the new background is not drawn"
kill -TERM "$lamp"
wait "$lamp"; status=$?
[ $status -eq 143 ] || fail "headless: exit status $status after SIGTERM (143 expected)"
echo "headless: broken edit kept the old theme, a renamed-over file reloaded"

# 2. A window.
start_xvfb
theme "$t" first "#102030"
"$lavalamp" --window --geometry 160x240 --theme "$t" 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
find_window() { win=$(xwininfo -name lavalamp 2>/dev/null | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p'); [ -n "$win" ]; }
shows() { "$xtool" snap "$win" "$tmp/shot.png" && corner_is "$tmp/shot.png" "$1"; }
poll 20 find_window || fail "window: none"
poll 20 shows "#102030" || fail "window: the first theme is not shown"
broken "$t"
poll 10 said "$t:4:" || fail "window: a broken edit gave no FILE:LINE"
sleep 0.5
alive "window after a broken edit"
shows "#102030" || fail "window: the old theme did not stay"
theme "$t" second "#306090"
poll 10 shows "#306090" || fail "window: the theme saved in place was not shown"
said "theme second ($t)" || fail "window: no word of the reload"
kill -TERM "$lamp"
wait "$lamp" || fail "window: exit status $?"
echo "reload: ok"
