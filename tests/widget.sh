# The desk widget under a private Xvfb: a 200x400 borderless window cut to the lamp's outline,
# T switches the theme, a left-drag moves it, the right-click menu switches the backend, and
# widget.cfg keeps position, size, theme and backend across runs; a broken widget.cfg is
# reported with its line, left untouched, and the widget starts with its defaults. Under a
# compositing manager (xcompmgr) the window is ARGB and the desktop shows through.
. tests/lib/xtest.sh
. tests/lib/widget.sh
field() { sed -n "s/^$1 = \(.*\);$/\1/p" "$cfg"; }

start_xvfb
"$lavalamp" --widget 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
info=$(xwininfo -id "$win")
echo "$info" | grep -q "Width: 200" && echo "$info" | grep -q "Height: 400" ||
    { echo "$info"; fail "the widget is not 200x400"; }
xprop -id "$win" _MOTIF_WM_HINTS | grep -q "= 0x2, 0x0," ||
    { xprop -id "$win" _MOTIF_WM_HINTS; fail "the widget asks for decorations"; }
# A desk widget among the windows (EWMH, set before it is mapped): a desktop window, out of
# the taskbar and pager, on every workspace, below other windows (tests/widget_wm.sh: what
# a window manager makes of it).
xprop -id "$win" _NET_WM_WINDOW_TYPE | grep -q "= _NET_WM_WINDOW_TYPE_DESKTOP$" ||
    { xprop -id "$win" _NET_WM_WINDOW_TYPE; fail "not a desktop window"; }
states=$(xprop -id "$win" _NET_WM_STATE)
for s in SKIP_TASKBAR SKIP_PAGER STICKY BELOW; do
    echo "$states" | grep -q "_NET_WM_STATE_$s" || fail "no _NET_WM_STATE_$s: $states"
done
echo "$states" | grep -q "_NET_WM_STATE_ABOVE" && fail "above other windows without --on-top"
xprop -id "$win" _NET_WM_DESKTOP | grep -q "= 4294967295$" ||
    { xprop -id "$win" _NET_WM_DESKTOP; fail "not on every workspace"; }
# One per user: a second one says so and ends; the first goes on.
timeout 20 "$lavalamp" --widget >"$tmp/second" 2>&1
status=$?
[ $status -eq 1 ] || { cat "$tmp/second"; fail "a second widget: status $status"; }
grep -q "the widget is already running (pid $lamp)" "$tmp/second" ||
    { cat "$tmp/second"; fail "a second widget did not say the first runs"; }
kill -0 "$lamp" || fail "the first widget ended when a second was started"
echo "widget: below, sticky, out of the taskbar; a second one refused"
# Cut to the lamp: the bounding shape is narrower than the window and inside it.
shaped() {
    xwininfo -shape -id "$win" | grep -Eq "Window shape extents: +([0-9]|1[0-9])[0-9]x"
}
poll 10 shaped || { xwininfo -shape -id "$win"; fail "the widget is not shaped to the lamp"; }

# T: the next theme; a drag: a new place. Both land in widget.cfg within a few seconds.
"$xtool" key "$win" t || fail "xtool key"
poll 10 sh -c "grep -q '^theme = ' '$cfg' && ! grep -q '^theme = \"astro\";' '$cfg'" ||
    { cat "$cfg" 2>/dev/null; fail "T did not change the kept theme"; }
theme=$(field theme)
x0=$(xwininfo -id "$win" | sed -n 's/.*Absolute upper-left X: *//p')
y0=$(xwininfo -id "$win" | sed -n 's/.*Absolute upper-left Y: *//p')
"$xtool" drag "$win" 100 200 160 250 || fail "xtool drag"
moved() { [ "$(field x)" = $((x0 + 60)) ] && [ "$(field y)" = $((y0 + 50)) ]; }
poll 10 moved || { cat "$cfg"; fail "the drag from +$x0+$y0 by 60,50 was not kept"; }
# A right click opens the menu (the window is not cut while it shows), on a panel in the
# middle: in a 200x400 window its 8 lines are 18 px apart from y = 129 (font pixels of 2,
# render_text.c), so line N is at y = 138 + 18 N. A click on line 1, "Next backend",
# switches the simulation; on line 5, "Large", makes the widget 300x600.
menu_line() {
    "$xtool" button "$win" 3 100 200 || fail "xtool button"
    poll 10 sh -c "! xwininfo -shape -id $win | grep -q 'Window shape extents'" ||
        fail "no menu after a right click (the window is still cut to the lamp)"
    sleep 0.3
    "$xtool" button "$win" 1 100 $((138 + 18 * $1)) || fail "xtool button"
}
menu_line 1
poll 10 sh -c "grep -q '^backend = ' '$cfg' && ! grep -q '^backend = \"particles\";' '$cfg'" ||
    { cat "$cfg"; fail "the menu's Next backend did not change the kept backend"; }
backend=$(field backend)
poll 10 shaped || fail "the window was not cut to the lamp again after the menu"
menu_line 5
large() { xwininfo -id "$win" | grep -q "Width: 300" && [ "$(field width)" = 300 ] &&
          [ "$(field height)" = 600 ]; }
poll 10 large || { xwininfo -id "$win"; cat "$cfg"; fail "the menu's Large did not make it 300x600"; }
stop "$lamp"
for key in width height backend on_top; do
    [ -n "$(field $key)" ] || { cat "$cfg"; fail "widget.cfg has no $key"; }
done
[ "$(field backend)" = "$backend" ] || { cat "$cfg"; fail "backend not kept"; }
echo "widget.cfg: theme $theme, backend $backend at +$((x0 + 60))+$((y0 + 50)), 300x600 from its menu"

# The next run starts where the last one ended, on top when asked (and keeps that).
"$lavalamp" --widget --on-top --diagnostics 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
info=$(xwininfo -id "$win")
echo "$info" | grep -q "Absolute upper-left X:  *$((x0 + 60))$" ||
    { echo "$info"; fail "the widget did not come back at its place"; }
# --diagnostics names the theme once the lamp is built (after the window is up).
poll 10 grep -q "^lavalamp: theme $(echo "$theme" | tr -d '"') .*, backend $(echo "$backend" | tr -d '"') " \
    "$tmp/err" || fail "the kept theme $theme and backend $backend were not used"
xprop -id "$win" _NET_WM_STATE | grep -q _NET_WM_STATE_ABOVE || { xprop -id "$win"; fail "--on-top not asked of the window manager"; }
xprop -id "$win" _NET_WM_STATE | grep -q _NET_WM_STATE_BELOW && fail "--on-top and below at once"
xprop -id "$win" _NET_WM_WINDOW_TYPE | grep -q "= _NET_WM_WINDOW_TYPE_DOCK$" ||
    { xprop -id "$win" _NET_WM_WINDOW_TYPE; fail "--on-top: not a dock window"; }
stop "$lamp"
[ "$(field on_top)" = true ] || { cat "$cfg"; fail "--on-top not kept"; }

# Hidden, it draws nothing and runs no physics: over about 1 s shown, 3 s hidden and 1 s
# shown again, the lamp lives (--stats: a line per simulated second) well under 5 s.
"$lavalamp" --widget --start cold --stats "$tmp/stats.csv" 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
sleep 1
"$xtool" unmap "$win" || fail "xtool unmap"
sleep 3
"$xtool" map "$win" || fail "xtool map"
sleep 1
stop "$lamp"
seconds=$(( $(wc -l <"$tmp/stats.csv") - 1 ))
[ "$seconds" -le 3 ] || fail "$seconds simulated seconds in 5 s with 3 s hidden: it did not pause"
echo "hidden for 3 s of 5: $seconds simulated seconds"

# A broken file: FILE:LINE, the defaults, and the file as it was.
printf 'width = 300;\nheight = ;\n' >"$cfg"
cp "$cfg" "$tmp/broken.cfg"
"$lavalamp" --widget 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
xwininfo -id "$win" | grep -q "Width: 200" || fail "a broken widget.cfg did not give the default size"
stop "$lamp"
grep -q "$cfg:2:" "$tmp/err" || fail "the broken line was not reported"
cmp -s "$cfg" "$tmp/broken.cfg" || fail "a broken widget.cfg was overwritten"
# A kept position on no monitor (one unplugged, or past X's 16-bit coordinates): the widget
# comes up on the screen, not lost off it.
printf 'x = 16000;\ny = 16000;\nwidth = 200;\nheight = 400;\n' >"$cfg"
"$lavalamp" --widget 2>"$tmp/err" &
lamp=$!; pids="$pids $lamp"
widget_window
info=$(xwininfo -id "$win")
wx=$(echo "$info" | sed -n 's/.*Absolute upper-left X: *//p')
wy=$(echo "$info" | sed -n 's/.*Absolute upper-left Y: *//p')
sw=$(xwininfo -root | sed -n 's/.*Width: *//p')
sh_=$(xwininfo -root | sed -n 's/.*Height: *//p')
[ "$wx" -ge 0 ] && [ "$wx" -le $((sw - 200)) ] && [ "$wy" -ge 0 ] && [ "$wy" -le $((sh_ - 400)) ] ||
    { echo "$info"; fail "a widget kept at +16000+16000 is at +$wx+$wy, off the ${sw}x$sh_ screen"; }
stop "$lamp"
echo "kept off-screen position: brought to +$wx+$wy"
# Under a compositing manager: an ARGB window, and the desktop shows through beside the lamp
# (on the screen, the corner of the widget has the root's own colour; its middle does not).
if command -v xcompmgr >/dev/null 2>&1; then
    rm -f "$cfg"
    xcompmgr >/dev/null 2>&1 &
    compositor=$!; pids="$pids $compositor"
    sleep 0.5
    "$lavalamp" --widget --geometry 200x400+300+100 2>"$tmp/err" &
    lamp=$!; pids="$pids $lamp"
    widget_window
    xwininfo -id "$win" | grep -q "Depth: 32" || { xwininfo -id "$win"; fail "no ARGB visual under a compositor"; }
    see_through() {
        "$xtool" snap root "$tmp/root.png" && "$xtool" pixels "$tmp/root.png" 5 5 305 105 400 300 >"$tmp/px" &&
        [ "$(sed -n 1p "$tmp/px")" = "$(sed -n 2p "$tmp/px")" ] &&
        [ "$(sed -n 1p "$tmp/px")" != "$(sed -n 3p "$tmp/px")" ]
    }
    poll 10 see_through || { cat "$tmp/px"; fail "the desktop does not show through the widget"; }
    # Clicks where nothing is drawn go to the desktop: the input shape is the lamp's outline,
    # narrower than the 200 px window.
    input_cut() {
        "$xtool" input-shape "$win" >"$tmp/input" &&
            grep -Eq "^[0-9]{2,} rectangles, ([0-9]|1[0-9])[0-9]x" "$tmp/input"
    }
    poll 10 input_cut || { cat "$tmp/input"; fail "the see-through widget takes clicks everywhere"; }
    # The compositor stops: no black box, the window is cut to the lamp instead.
    kill "$compositor"; wait "$compositor" 2>/dev/null
    poll 10 shaped || { xwininfo -shape -id "$win"; fail "no cut to the lamp after the compositor stopped"; }
    poll 10 see_through || { cat "$tmp/px"; fail "black around the lamp after the compositor stopped"; }
    stop "$lamp"
    echo "compositor: ARGB widget, the desktop shows through, clicks too; cut when it stops"
else
    echo "xcompmgr is not installed: the compositor case was not checked"
fi
echo "widget: ok"
