#!/bin/sh
# Renders docs/images/desktop-*.png with the lavalamp in BUILD (default build) on a private
# Xvfb, as docs/DESKTOP.md shows them: the widget's menu on an ordinary screen and on a 2x
# one (Xft.dpi 192), and --root on two monitors of 480x512 side by side. Seed 1, so the lamps are
# the same each time. Run from the top of the tree after `make check` (it needs the tests'
# xtool):
#   sh docs/images/desktop.sh [BUILD]
set -eu
BUILD=${1:-build}
. tests/lib/xtest.sh
out=docs/images
widget_menu() {   # NAME: the widget's menu, opened with M, into desktop-NAME.png
    rm -f "$XDG_CONFIG_HOME/lavalamp/widget.cfg"
    "$lavalamp" --widget --seed 1 2>/dev/null &
    lamp=$!; pids="$pids $lamp"
    poll 20 sh -c "xwininfo -name 'lavalamp widget' | grep -q IsViewable" || fail "no widget"
    win=$(xwininfo -name "lavalamp widget" | sed -n 's/.*Window id: \(0x[0-9a-f]*\).*/\1/p')
    sleep 2
    "$xtool" key "$win" m
    sleep 1
    "$xtool" snap "$win" "$out/desktop-$1.png"
    kill "$lamp"; wait "$lamp" 2>/dev/null || true
    echo "desktop-$1.png"
}
XVFB_SCREEN=2048x1024x24
export XVFB_SCREEN
start_xvfb
widget_menu menu-1x
"$xtool" xft-dpi 192
widget_menu menu-2x
"$xtool" xft-dpi 96
"$xtool" monitors 480x512+0+0 480x512+480+0
env -u XSCREENSAVER_WINDOW "$lavalamp" --root --seed 1 2>/dev/null &
lamp=$!; pids="$pids $lamp"
sleep 5
"$xtool" snap root "$out/desktop-monitors.png" 960x512+0+0
kill "$lamp"; wait "$lamp" 2>/dev/null || true
echo "desktop-monitors.png"
