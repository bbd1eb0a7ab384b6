#!/bin/sh
# `make run`: the default lamp in a window, or, with no display, one headless frame whose
# path is printed.
program=${1:-build/lavalamp}
if [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ]; then
    exec "$program"
fi
out="$(dirname "$program")/lavalamp.png"
echo "run: no display (DISPLAY and WAYLAND_DISPLAY are unset): rendering headless" >&2
# A minute of simulated time first, so the lamp has warmed up and the wax is moving.
"$program" --headless --frames 1 --time-scale 60 --rate 1 --size 600x900 --output "$out" || exit $?
echo "run: the lamp is in $out"
