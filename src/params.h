/* Parameter values for a run: descriptor defaults, then the --quality level's preset, then
   the theme's group, then --set, each checked against the descriptor's type and range. Also
   the host's own parameters (the surface, the room). */
#ifndef LAVA_PARAMS_H
#define LAVA_PARAMS_H

#include <stdio.h>
#include "cli.h"
#include "lavalamp/backend.h"
#include "theme.h"

#define LAVA_PARAMS_MAX 64

/* Parameters the host itself owns: the surface drawn from metaball groups, and the room the
   lamp stands in (lava_session_make_lamp). */
enum { LAVA_HOST_GRID_CELL, LAVA_HOST_ISO_THRESHOLD, LAVA_HOST_ROOM_TEMPERATURE,
       LAVA_HOST_PARAM_COUNT };
extern const lava_param_desc lava_host_params[LAVA_HOST_PARAM_COUNT];

typedef struct lava_param_values {
    double backend[LAVA_PARAMS_MAX];   /* one per backend descriptor parameter */
    double host[LAVA_HOST_PARAM_COUNT];
} lava_param_values;

/* Index of key in a parameter table, or -1. */
int lava_params_index(const lava_param_desc *params, uint32_t count, const char *key);

/* The index of the backend's parameter playing `role` (lava_backend.role_keys), or -1 if it
   has none. */
int lava_params_role_index(const lava_backend *backend, lava_param_role role);

/* A role in words, for messages ("amount of wax", "bond strength"...). */
const char *lava_params_role_name(lava_param_role role);

/* Checks a value against a parameter's type and range; on failure writes e.g.
   "must be a whole number between 1 and 20000, got 2.5" into why and returns -1. */
int lava_params_check(const lava_param_desc *param, double value, char *why, size_t why_size);

/* Resolves every value at the backend's default quality level; the same as
   lava_params_resolve_quality with LAVA_QUALITY_BACKEND_DEFAULT. Theme keys the backend
   lacks are warnings ("FILE:LINE: ..."); a theme value out of range is an error with
   FILE:LINE; a --set key that neither the backend nor the
   host has, or a value out of range, is an error naming the option as the user wrote it and
   the allowed range. Returns 0, -1 (the theme is at fault) or -2 (the command line is),
   with err set. theme may be NULL. */
int lava_params_resolve(const lava_backend *backend, const lava_theme *theme,
                        const lava_setting *sets, int set_count, lava_param_values *values,
                        char *err, size_t err_size, lava_warn_fn *warn, void *warn_user);

/* Resolves every value at a quality level (LAVA_QUALITY_BACKEND_DEFAULT: the backend's
   default): defaults < the backend's preset for that level (none: the defaults) < theme <
   sets. A preset key the backend and host lack, or a preset
   value out of its range, is the backend's fault: -1 with err naming backend, level and key. */
int lava_params_resolve_quality(const lava_backend *backend, lava_quality quality,
                                const lava_theme *theme, const lava_setting *sets,
                                int set_count, lava_param_values *values, char *err,
                                size_t err_size, lava_warn_fn *warn, void *warn_user);

/* The level a backend runs at without --quality: the one its descriptor names (the plugin
   loader has checked that it names a preset), else LAVA_QUALITY_FALLBACK. */
lava_quality lava_params_default_quality(const lava_backend *backend);

/* The backend's preset for a level, or NULL if it has none (an ABI 1.0 plugin has none).
   LAVA_QUALITY_BACKEND_DEFAULT: the default level's. */
const lava_quality_preset *lava_params_preset(const lava_backend *backend, lava_quality quality);

/* Prints a parameter table: key, type, range, default, live, help; one line each. */
void lava_params_print(FILE *out, const lava_param_desc *params, uint32_t count,
                       const char *indent);

/* Prints the backend's quality levels, one line each: "medium (default): particles=1500 ...";
   nothing for a backend without presets. */
void lava_params_print_presets(FILE *out, const lava_backend *backend, const char *indent);

#endif
