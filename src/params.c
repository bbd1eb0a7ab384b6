/* Parameter resolution: defaults < quality preset < theme group < command line, each value
   checked once here so backends receive only values inside their own declared ranges. */
#include "params.h"

#include "cli.h"
#include "lavalamp/error.h"
#include "surface.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

const lava_param_desc lava_host_params[LAVA_HOST_PARAM_COUNT] = {
    [LAVA_HOST_GRID_CELL] = {
        "grid_cell", "surface grid cell size for metaball wax, cm (0 = sized to the view; a "
        "cell under 0.05 is drawn at 0.05)",
        LAVA_PARAM_FLOAT, 0.0, LAVA_SURFACE_DEFAULT_MAX_CELL, 0.0, 1},
    [LAVA_HOST_ISO_THRESHOLD] = {
        "iso_threshold", "iso level of the wax surface, as a fraction of one ball's peak field "
        "(3D wax is drawn at its own volume: there it is only the first guess)",
        LAVA_PARAM_FLOAT, 0.05, 0.95, 0.5, 1},
    [LAVA_HOST_ROOM_TEMPERATURE] = {
        "room_temperature", "the room's temperature, C (0 = the theme's room.temperature, "
        "21 unless it says): a cold room keeps the wax low, a hot one keeps it up",
        LAVA_PARAM_FLOAT, 0.0, 40.0, 0.0, 0},
};

static const char *const role_names[LAVA_ROLE_COUNT] = {
    [LAVA_ROLE_AMOUNT] = "amount of wax",
    [LAVA_ROLE_SUBSTEPS] = "substeps",
    [LAVA_ROLE_BOND_STRENGTH] = "bond strength",
    [LAVA_ROLE_SPLIT_DISTANCE] = "split distance",
    [LAVA_ROLE_STEP_RATE] = "step rate",
};

const char *lava_params_role_name(lava_param_role role)
{
    return (unsigned)role < LAVA_ROLE_COUNT ? role_names[role] : "unknown role";
}

int lava_params_role_index(const lava_backend *b, lava_param_role role)
{
    if (!b || !b->role_keys || (unsigned)role >= b->role_count || !b->role_keys[role])
        return -1;
    return lava_params_index(b->params, b->param_count, b->role_keys[role]);
}

int lava_params_index(const lava_param_desc *params, uint32_t count, const char *key)
{
    for (uint32_t i = 0; i < count; i++)
        if (strcmp(params[i].key, key) == 0)
            return (int)i;
    return -1;
}

static const char *type_name(lava_param_type t)
{
    return t == LAVA_PARAM_INT ? "int" : t == LAVA_PARAM_BOOL ? "bool" : "float";
}

int lava_params_check(const lava_param_desc *p, double v, char *why, size_t n)
{
    if (!isfinite(v))
        return lava_fail(why, n, "must be a finite number");
    if (p->type == LAVA_PARAM_BOOL) {
        if (v != 0.0 && v != 1.0)
            return lava_fail(why, n, "must be 0 or 1, got %g", v);
        return 0;
    }
    int whole = p->type == LAVA_PARAM_INT;
    if ((whole && v != floor(v)) || v < p->min || v > p->max)
        return lava_fail(why, n, "must be %sbetween %g and %g, got %g",
                         whole ? "a whole number " : "", p->min, p->max, v);
    return 0;
}

/* Finds key in the backend's table or the host's; returns the slot to write, or NULL. */
static double *slot_for(const lava_backend *b, lava_param_values *values, const char *key,
                        const lava_param_desc **desc)
{
    int i = lava_params_index(b->params, b->param_count, key);
    if (i >= 0) {
        *desc = &b->params[i];
        return &values->backend[i];
    }
    i = lava_params_index(lava_host_params, LAVA_HOST_PARAM_COUNT, key);
    if (i >= 0) {
        *desc = &lava_host_params[i];
        return &values->host[i];
    }
    return NULL;
}

static void list_keys(const lava_backend *b, char *out, size_t n)
{
    size_t used = 0;
    out[0] = '\0';
    for (uint32_t i = 0; i < b->param_count + LAVA_HOST_PARAM_COUNT && used < n; i++) {
        const char *key = i < b->param_count ? b->params[i].key
                                             : lava_host_params[i - b->param_count].key;
        used += (size_t)snprintf(out + used, n - used, "%s%s", i ? ", " : "", key);
    }
}

lava_quality lava_params_default_quality(const lava_backend *b)
{
    for (int q = 0; b->default_quality && q < LAVA_QUALITY_COUNT; q++)
        if (strcmp(b->default_quality, lava_cli_quality_name((lava_quality)q)) == 0)
            return (lava_quality)q;
    return LAVA_QUALITY_FALLBACK;
}

const lava_quality_preset *lava_params_preset(const lava_backend *b, lava_quality quality)
{
    if (quality == LAVA_QUALITY_BACKEND_DEFAULT)
        quality = lava_params_default_quality(b);
    const char *name = lava_cli_quality_name(quality);
    for (uint32_t i = 0; b->presets && i < b->preset_count; i++)
        if (b->presets[i].name && strcmp(b->presets[i].name, name) == 0)
            return &b->presets[i];
    return NULL;
}

int lava_params_resolve(const lava_backend *b, const lava_theme *theme,
                        const lava_setting *sets, int set_count, lava_param_values *values,
                        char *err, size_t n, lava_warn_fn *warn, void *warn_user)
{
    return lava_params_resolve_quality(b, LAVA_QUALITY_BACKEND_DEFAULT,
                                       theme, sets, set_count, values, err, n, warn, warn_user);
}

int lava_params_resolve_quality(const lava_backend *b, lava_quality quality,
                                const lava_theme *theme, const lava_setting *sets,
                                int set_count, lava_param_values *values, char *err, size_t n,
                                lava_warn_fn *warn, void *warn_user)
{
    if (b->param_count > LAVA_PARAMS_MAX)
        return lava_fail(err, n, "backend '%s' declares %u parameters; at most %d are supported",
                         b->name, b->param_count, LAVA_PARAMS_MAX);
    for (uint32_t i = 0; i < b->param_count; i++)
        values->backend[i] = b->params[i].def;
    for (int i = 0; i < LAVA_HOST_PARAM_COUNT; i++)
        values->host[i] = lava_host_params[i].def;

    char why[256];
    const lava_quality_preset *preset = lava_params_preset(b, quality);
    for (uint32_t i = 0; preset && i < preset->value_count; i++) {
        const lava_preset_value *pv = &preset->values[i];
        const lava_param_desc *desc;
        double *slot = pv->key ? slot_for(b, values, pv->key, &desc) : NULL;
        if (!slot)
            return lava_fail(err, n, "backend '%s': quality '%s' sets '%s', which is no parameter",
                             b->name, preset->name, pv->key ? pv->key : "(null)");
        if (lava_params_check(desc, pv->value, why, sizeof why) != 0)
            return lava_fail(err, n, "backend '%s': quality '%s': %s %s", b->name, preset->name,
                             pv->key, why);
        *slot = pv->value;
    }

    const lava_theme_group *group = theme ? lava_theme_group_for(theme, b->name) : NULL;
    for (int i = 0; group && i < group->param_count; i++) {
        const lava_theme_param *tp = &group->params[i];
        const lava_param_desc *desc;
        double *slot = slot_for(b, values, tp->key, &desc);
        if (!slot) {
            if (warn) {
                char msg[4096 + 512];
                snprintf(msg, sizeof msg, "%s:%d: backend '%s' has no parameter '%s' (ignored)",
                         theme->path, tp->line, b->name, tp->key);
                warn(warn_user, msg);
            }
            continue;
        }
        if (lava_params_check(desc, tp->value, why, sizeof why) != 0)
            return lava_fail(err, n, "%s:%d: parameters.%s.%s %s", theme->path, tp->line, b->name,
                             tp->key, why);
        *slot = tp->value;
    }

    for (int i = 0; i < set_count; i++) {
        const lava_param_desc *desc;
        double *slot;
        if (sets[i].by_role) {
            int r = lava_params_role_index(b, sets[i].role);
            if (r < 0) {
                if (warn) {
                    char msg[512];
                    snprintf(msg, sizeof msg, "%s: backend '%s' has no %s parameter (ignored)",
                             sets[i].origin, b->name, lava_params_role_name(sets[i].role));
                    warn(warn_user, msg);
                }
                continue;
            }
            desc = &b->params[r];
            slot = &values->backend[r];
        } else {
            slot = slot_for(b, values, sets[i].key, &desc);
        }
        if (!slot) {
            char keys[1024];
            list_keys(b, keys, sizeof keys);
            lava_fail(err, n, "%s: backend '%s' has no parameter '%s' (it has: %s)",
                      sets[i].origin, b->name, sets[i].key, keys);
            return -2;
        }
        double v;
        if (lava_cli_parse_double(sets[i].value, &v) != 0) {
            lava_fail(err, n, "%s: '%s' is not a number", sets[i].origin, sets[i].value);
            return -2;
        }
        if (sets[i].clamp && desc->type != LAVA_PARAM_BOOL && isfinite(v)) {
            double c = fmin(desc->max, fmax(desc->min, desc->type == LAVA_PARAM_INT ? round(v)
                                                                                     : v));
            if (c != v && warn) {
                char msg[512];
                snprintf(msg, sizeof msg, "%s: %s takes %g..%g, using %g", sets[i].origin,
                         desc->key, desc->min, desc->max, c);
                warn(warn_user, msg);
            }
            v = c;
        }
        if (lava_params_check(desc, v, why, sizeof why) != 0) {
            lava_fail(err, n, "%s: %s %s", sets[i].origin, desc->key, why);
            return -2;
        }
        *slot = v;
    }
    return 0;
}

void lava_params_print(FILE *out, const lava_param_desc *params, uint32_t count,
                       const char *indent)
{
    for (uint32_t i = 0; i < count; i++) {
        const lava_param_desc *p = &params[i];
        char range[64];
        if (p->type == LAVA_PARAM_BOOL)
            snprintf(range, sizeof range, "0|1");
        else
            snprintf(range, sizeof range, "%g..%g", p->min, p->max);
        fprintf(out, "%s%-16s %-5s %-14s default %-8g%s %s\n", indent, p->key, type_name(p->type),
                range, p->def, p->live ? " live" : "     ", p->help ? p->help : "");
    }
}

void lava_params_print_presets(FILE *out, const lava_backend *b, const char *indent)
{
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
        const lava_quality_preset *p = lava_params_preset(b, (lava_quality)q);
        if (!p)
            continue;
        fprintf(out, "%s%s%s:", indent, p->name,
                q == (int)lava_params_default_quality(b) ? " (default)" : "");
        for (uint32_t i = 0; i < p->value_count; i++)
            fprintf(out, " %s=%g", p->values[i].key ? p->values[i].key : "?", p->values[i].value);
        fputc('\n', out);
    }
}
