/* The heating coil a theme may put at the bottom of the bottle (lava_theme.coil), as a tube
   along a helix: seen, not simulated. */
#ifndef LAVA_COIL_H
#define LAVA_COIL_H

#include "geometry.h"
#include "theme.h"

/* Rings along the helix each turn, and vertices around the wire. */
#define LAVA_COIL_RINGS_PER_TURN 32
#define LAVA_COIL_SIDES 8

/* Builds the theme's coil into g (emptied first): a closed tube wound counter-clockwise seen
   from outside, ends capped, resting on the glass's bottom. Nothing when the theme has no
   coil. Returns 0, or -1 when out of memory. */
int lava_coil_build(const lava_theme *theme, lava_geometry *g);

#endif
