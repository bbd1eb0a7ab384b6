/* Lamp themes: one libconfig file describes one lamp (glass, base, cap, colours, wax, backend).
   Loading validates everything and reports problems as "FILE:LINE: what is wrong". */
#ifndef LAVA_THEME_H
#define LAVA_THEME_H

#include <stddef.h>
#include "lavalamp/backend.h"

#define LAVA_THEME_MAX_SECTIONS 16
#define LAVA_THEME_MAX_GROUPS 8
#define LAVA_THEME_MAX_GROUP_PARAMS 32
#define LAVA_NAME_MAX 64

typedef struct lava_rgb { float r, g, b; } lava_rgb;

typedef enum lava_section_shape {
    LAVA_SECTION_CYLINDER, /* radius `bottom` all the way up */
    LAVA_SECTION_CONE,     /* truncated cone from `bottom` to `top` radius */
    LAVA_SECTION_DISC,     /* flat-topped disc: a cylinder of radius `bottom`, closed */
    LAVA_SECTION_CURVE     /* radius polynomial of s in [0,1] over the section: sculpted */
} lava_section_shape;

/* One slice of a base or cap profile (a surface of revolution), in cm. */
typedef struct lava_section {
    lava_section_shape shape;
    double height;          /* > 0 */
    double bottom, top;     /* radii at the section's lower and upper ends */
    int degree;             /* LAVA_SECTION_CURVE only */
    double coeff[LAVA_BOTTLE_MAX_DEGREE + 1];
} lava_section;

/* Radius of a section at s in [0,1] (0 = its lower end). */
double lava_section_radius(const lava_section *section, double s);

/* Backend parameters a theme sets, kept as written until the backend is known. */
typedef struct lava_theme_param {
    char key[LAVA_NAME_MAX];
    double value;
    int line;
} lava_theme_param;

typedef struct lava_theme_group {
    char backend[LAVA_NAME_MAX];
    int line;
    lava_theme_param params[LAVA_THEME_MAX_GROUP_PARAMS];
    int param_count;
} lava_theme_group;

/* The coil a lamp may have at the bottom of its bottle (a spring that breaks the wax's
   surface tension in a real lamp; here it is seen, not simulated). */
typedef struct lava_coil {
    double turns;                    /* 0: no coil */
    double radius;                   /* cm, of the helix about the axis */
    double height;                   /* cm, from the glass's bottom to the top turn's centre */
    double wire;                     /* cm, the wire's radius */
} lava_coil;

typedef struct lava_theme {
    char name[LAVA_NAME_MAX];
    char description[256];
    char path[4096];                 /* file it came from */

    lava_bottle bottle;              /* glass interior */
    double glass_thickness;          /* cm */
    lava_section base[LAVA_THEME_MAX_SECTIONS]; /* listed from the table up to the glass */
    int base_count;
    lava_section cap[LAVA_THEME_MAX_SECTIONS];  /* listed from the glass up */
    int cap_count;

    lava_coil coil;
    lava_rgb wax, wax_hot, liquid, glass, base_colour, cap_colour, background, light;
    lava_rgb coil_colour;
    double glass_opacity;            /* 0 clear .. 1 opaque */
    double liquid_opacity;           /* how strongly the liquid tints what is behind it */
    double liquid_index;             /* refractive index: the bottle is a lens across */
    double wax_light_depth;          /* cm of wax over which the bulb's light falls to 1/e */

    double wax_fraction;             /* wax volume / bottle volume */
    double bulb_power;               /* W */
    double room_temperature;         /* C: the room the lamp stands in */

    char backend[LAVA_NAME_MAX];     /* default backend */
    lava_theme_group groups[LAVA_THEME_MAX_GROUPS];
    int group_count;
} lava_theme;

/* Receives each warning (e.g. an unknown key), already formatted as "FILE:LINE: ...". */
typedef void lava_warn_fn(void *user, const char *message);

/* Loads and validates a theme file. Returns 0, or -1 with "FILE:LINE: what is wrong" in err. */
int lava_theme_load(const char *path, lava_theme *theme, char *err, size_t err_size,
                    lava_warn_fn *warn, void *warn_user);

/* Same from text in memory; `name` stands for the file name in messages. */
int lava_theme_load_string(const char *text, const char *name, lava_theme *theme,
                           char *err, size_t err_size, lava_warn_fn *warn, void *warn_user);

/* Checks libconfig text the way a theme's is checked before libconfig reads it: no
   @include, the grammar, integers that fit, at most a theme's number of values. For other
   files the program reads with libconfig (the widget's). 0, or -1 with "NAME:LINE: why". */
int lava_config_check_text(const char *name, const char *text, char *err, size_t n);

/* Fills lamp (physics view of the theme: bottle, wax fraction and volume, bulb power). */
void lava_theme_lamp(const lava_theme *theme, lava_lamp *lamp);

/* Volume of the glass interior, cm^3. */
double lava_bottle_volume(const lava_bottle *bottle);

/* Total height of base sections (below y = 0) and of cap sections (above the glass). */
double lava_theme_base_height(const lava_theme *theme);
double lava_theme_cap_height(const lava_theme *theme);

/* The theme's parameter group for a backend, or NULL. */
const lava_theme_group *lava_theme_group_for(const lava_theme *theme, const char *backend);

/* Resolves NAME or PATH to a file: a name containing '/' or ending in ".cfg" is a path;
   otherwise NAME.cfg is looked up along lava_paths' theme directories. Returns 0, or -1
   with a message listing the directories searched. */
int lava_theme_find(const char *name_or_path, char *path, size_t path_size,
                    char *err, size_t err_size);

/* Calls fn for every theme file found along the theme directories (first one wins for a
   name that appears twice), in name order. Returns the number found. */
typedef void lava_theme_list_fn(void *user, const char *path);
int lava_theme_list(lava_theme_list_fn *fn, void *user);

#endif
