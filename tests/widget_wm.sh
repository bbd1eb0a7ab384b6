# The desk widget under a real window manager (openbox) on a private Xvfb: a desktop window
# below a normal window, left in place when a panel asks to "show desktop" while the normal
# one is hidden; O makes it a dock above the normal window, still left by "show desktop".
# Then on a 2x screen (Xft.dpi 192, as a HiDPI desktop sets it): the widget opens at twice
# its size and its menu's text is twice as large (a click on a line at the 2x layout picks
# that line's entry).
. tests/lib/xtest.sh
export XVFB_LOG="$tmp/xvfb.log"
XVFB_SCREEN=1920x1200x24
export XVFB_SCREEN
. tests/lib/widget.sh
command -v openbox >/dev/null 2>&1 || fail "openbox is not installed (packaging/install-deps.sh installs it)"

start_xvfb
# The window manager sees the system's data (its themes); only the lamp is isolated.
env -u XDG_DATA_DIRS openbox --sm-disable >"$tmp/openbox.log" 2>&1 &
pids="$pids $!"
poll 10 sh -c "xprop -root _NET_SUPPORTING_WM_CHECK | grep -q 'window id'" || fail "openbox did not start"

viewable() { xwininfo -id "$1" | grep -q "IsViewable"; }
unmapped() { xwininfo -id "$1" | grep -q "IsUnMapped"; }
# stacking: the managed windows, bottom first.
stacking() { xprop -root _NET_CLIENT_LIST_STACKING | sed 's/.*# //; s/,//g'; }
first_of() { [ "$(stacking | cut -d' ' -f1)" = "$1" ]; }
last_of() { [ "$(stacking | awk '{print $NF}')" = "$1" ]; }

"$lavalamp" --widget --geometry 200x400+100+100 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
"$xtool" create 500x500 normal >"$tmp/normal" &
creator=$!; pids="$pids $creator"
poll 10 test -s "$tmp/normal" || fail "xtool create"
normal=$(cat "$tmp/normal")
poll 10 viewable "$normal" || fail "the normal window was not mapped"
poll 10 first_of "$win" || { stacking; cat "$tmp/openbox.log"; fail "the widget is not below the normal window"; }
"$xtool" show-desktop 1 || fail "xtool show-desktop"
poll 10 unmapped "$normal" || fail "show desktop did not hide the normal window"
viewable "$win" || fail "show desktop hid the widget"
"$xtool" show-desktop 0
poll 10 viewable "$normal" || fail "the normal window did not come back"
echo "openbox: the widget is a desktop window below the others, left by show desktop"

"$xtool" key "$win" o || fail "xtool key o"
dock_above() {
    xprop -id "$win" _NET_WM_WINDOW_TYPE | grep -q "_NET_WM_WINDOW_TYPE_DOCK$" && last_of "$win"
}
poll 10 dock_above || { xprop -id "$win" _NET_WM_WINDOW_TYPE; stacking; fail "O: not a dock above the normal window"; }
xwininfo -id "$win" | grep -q "Absolute upper-left X:  *100$" || fail "O moved the widget"
"$xtool" show-desktop 1
poll 10 unmapped "$normal" || fail "show desktop did not hide the normal window"
viewable "$win" || fail "show desktop hid the widget on top"
"$xtool" show-desktop 0
stop "$lamp"
grep -q "^on_top = true;" "$cfg" || { cat "$cfg"; fail "O not kept"; }
echo "openbox: O makes it a dock above the others, also left by show desktop"

kill "$creator"   # its window goes: the widget below it is clicked next

# A 2x screen: 400x800 for a first run, the menu at twice the size: 8 lines 36 px apart from
# y = 258 in a 400x800 window, so line N is at y = 276 + 36 N; line 3, "Small", is 280x560.
rm -f "$cfg"
"$xtool" xft-dpi 192 || fail "xtool xft-dpi"
"$lavalamp" --widget 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
xwininfo -id "$win" | grep -q "Width: 400" && xwininfo -id "$win" | grep -q "Height: 800" ||
    { xwininfo -id "$win"; fail "on a 2x screen the widget is not 400x800"; }
# A lamp is drawn (the window is cut to it), then the menu opens (it is not cut while shown).
poll 10 sh -c "xwininfo -shape -id $win | grep -q 'Window shape extents'" || fail "not cut to the lamp"
"$xtool" button "$win" 3 200 400 || fail "xtool button"
poll 10 sh -c "! xwininfo -shape -id $win | grep -q 'Window shape extents'" || fail "no menu"
sleep 0.3
"$xtool" button "$win" 1 200 $((276 + 36 * 3)) || fail "xtool button"
small() { xwininfo -id "$win" | grep -q "Width: 280" && grep -q "^width = 280;" "$cfg"; }
poll 10 small || { xwininfo -id "$win"; cat "$cfg"; fail "the 2x menu's Small did not make it 280x560"; }
stop "$lamp"
echo "2x screen: a 400x800 widget, its menu twice as large; Small is 280x560"
echo "widget_wm: ok"
