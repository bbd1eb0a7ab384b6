/* The lamp's static parts as surfaces of revolution: base, cap, glass and liquid boundary,
   lathed from a theme's profiles into triangle lists the renderer uploads once per theme. */
#ifndef LAVA_LATHE_H
#define LAVA_LATHE_H

#include "geometry.h"
#include "theme.h"

/* The four lathed parts, and the coil (coil.h). Each is a closed surface wound
   counter-clockwise seen from outside, with smooth normals within a section and creases where
   sections meet. Vertex temperature is 0 everywhere except the base's top disc (1): the
   opening the bulb shines through, which the renderer makes glow. */
typedef struct lava_lamp_geometry {
    lava_geometry base;   /* base sections from the table (y = -base height) up to y = 0 */
    lava_geometry cap;    /* cap sections from the glass top (y = bottle height) up */
    lava_geometry glass;  /* outer glass surface: inner radius + glass thickness, ends closed */
    lava_geometry liquid; /* inner glass surface r(y) = the liquid's boundary, ends closed */
    lava_geometry coil;   /* the theme's coil in the liquid, or empty */
} lava_lamp_geometry;

/* Tessellation: segments around the axis, and the profile step along it for curved parts
   (so taller parts get proportionally more rings). */
typedef struct lava_lathe_options {
    int segments;         /* around the axis, clamped to [8, 1024]; default 64 */
    double step;          /* cm between rings of curved profiles, clamped to [0.05, 50]; 0.5 */
} lava_lathe_options;

#define LAVA_LATHE_DEFAULT_SEGMENTS 64
#define LAVA_LATHE_DEFAULT_STEP 0.5

/* Builds all the parts with the default tessellation. `out` must be zeroed or hold earlier
   results (their memory is reused). Returns 0, or -1 when out of memory. */
int lava_lathe_build_lamp(const lava_theme *theme, lava_lamp_geometry *out);

/* Same with explicit tessellation; options may be NULL for the defaults. */
int lava_lathe_build_lamp_ex(const lava_theme *theme, const lava_lathe_options *options,
                             lava_lamp_geometry *out);

/* Frees the parts and zeroes out. */
void lava_lathe_free(lava_lamp_geometry *out);

/* Radius of the lamp's outline at height y: the largest of glass outer surface, base and cap
   at that height (both neighbours at a junction), 0 above and below the lamp. */
double lava_lathe_silhouette_radius(const lava_theme *theme, double y);

/* The lamp's extent: bottom of the base, top of the cap and the largest outline radius, as
   the lathe builds them (sections with unusable heights are skipped, as in the geometry). */
void lava_lathe_bounds(const lava_theme *theme, double *y_bottom, double *y_top,
                       double *max_radius);

/* Vertical rings a curved profile of this height gets at this step (at least 2). */
int lava_lathe_rings(double height, double step);

#endif
