/* What the theme loader's files share (private to src/theme*.c): the limits, the loader's
   message sink and the steps one file hands another. */
#ifndef LAVA_THEME_INTERNAL_H
#define LAVA_THEME_INTERNAL_H

#include "theme.h"

#include <libconfig.h>
#include <stddef.h>


#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- Limits (documented in docs/THEMES.md; keep the two in step) ------------------------- */

#define THEME_FILE_MAX (1024 * 1024)  /* a theme is a few hundred bytes; refuse junk early */
#define THEME_MAX_VALUES 4096         /* settings and elements: the shipped themes have < 200 */
#define BOTTLE_HEIGHT_MIN 5.0
#define BOTTLE_HEIGHT_MAX 200.0
#define BOTTLE_RADIUS_MIN 0.2        /* narrower than this the wax could not pass */
#define BOTTLE_RADIUS_MAX 100.0
#define COEFF_ABS_MAX 10000.0
#define GLASS_MIN 0.05
#define GLASS_MAX 3.0
#define GLASS_DEFAULT 0.4
#define SECTION_HEIGHT_MIN 0.05
#define SECTION_HEIGHT_MAX 100.0
#define SECTION_RADIUS_MAX 150.0
#define WAX_MIN 0.01
#define WAX_MAX 0.5
#define WAX_DEFAULT 0.12
#define BULB_MIN 5.0
#define BULB_MAX 200.0
#define BULB_DEFAULT 40.0
#define ROOM_MIN 0.0
#define ROOM_MAX 40.0
#define ROOM_DEFAULT 21.0 /* C: the room the backends' liquids are given for (LAVA_KIT_ROOM_*) */
#define GLASS_OPACITY_DEFAULT 0.15
#define LIQUID_OPACITY_DEFAULT 0.35
#define DEFAULT_BACKEND "particles"
#define LIQUID_INDEX_MIN 1.0
#define LIQUID_INDEX_MAX 2.0
#define LIQUID_INDEX_DEFAULT 1.37   /* water with about 30% propylene glycol */
#define WAX_LIGHT_DEPTH_MIN 0.2
#define WAX_LIGHT_DEPTH_MAX 20.0
#define WAX_LIGHT_DEPTH_DEFAULT 3.0
/* The heating coil at the bottom of the bottle: a few turns of spring on the glass. */
#define COIL_TURNS_MIN 1.0
#define COIL_TURNS_MAX 24.0
#define COIL_TURNS_DEFAULT 4.0
#define COIL_WIRE_MIN 0.02
#define COIL_WIRE_MAX 1.0
#define COIL_WIRE_DEFAULT 0.1
#define COIL_RADIUS_DEFAULT 0.6       /* of the bottle's bottom radius */
#define COIL_HEIGHT_DEFAULT 0.06      /* of the bottle's height */
#define COIL_HEIGHT_MAX 0.5           /* of the bottle's height */

/* Dense sampling plus the derivative's roots finds a polynomial's extremes reliably. */
#define POLY_SAMPLES 1000
#define VOLUME_INTERVALS 512

/* ---- Messages ---------------------------------------------------------------------------- */

typedef struct theme_loader {
    const char *file;
    char *err;
    size_t err_size;
    lava_warn_fn *warn;
    void *warn_user;
} theme_loader;

/* Writes "FILE:LINE: message" into the loader's error buffer (no line when line <= 0);
   returns -1 so callers can return it (theme.c). */
int theme_fail(const theme_loader *ld, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* Hands "FILE:LINE: message" to the loader's warning callback, if any (theme.c). */
void theme_warn(const theme_loader *ld, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* ---- Steps ------------------------------------------------------------------------------- */

/* Where a polynomial on [0,1] is smallest and largest, and the lowest t where it drops below
   `floor` (-1 if nowhere): dense samples plus the derivative's sign changes, bisected. */
typedef struct theme_poly_extremes {
    double min, t_min, max, t_max;
    double t_below;
} theme_poly_extremes;

/* The polynomial c[0] + c[1] t + ... of the given degree (clamped) at t (theme_shape.c). */
double lava_theme_poly_eval(const double *c, int degree, double t);

/* The extremes of the polynomial on [0,1] (theme_shape.c). */
theme_poly_extremes lava_theme_poly_scan(const double *c, int degree, double floor);

/* Refuses any "@include" line (theme_syntax.c). */
int lava_theme_refuse_include(const theme_loader *ld, const char *text);

/* Checks the text against libconfig's grammar with FILE:LINE messages (theme_syntax.c). */
int lava_theme_check_syntax(const theme_loader *ld, const char *text);

/* Reads and checks a parsed theme's settings into t (theme_parse.c). */
int lava_theme_parse(const theme_loader *ld, const config_setting_t *root, lava_theme *t);

#endif
