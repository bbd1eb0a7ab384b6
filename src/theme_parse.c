/* Theme settings read and checked: typed getters with ranges, then each part of a theme
   (bottle, base and cap sections, colours, wax, bulb, backend and its parameters). */
#include "theme_internal.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int line_of(const config_setting_t *s)
{
    int line = s ? (int)config_setting_source_line(s) : 0;
    return line > 0 ? line : 1;
}

/* ---- Reading settings --------------------------------------------------------------------- */

static const char *type_name(const config_setting_t *s)
{
    switch (config_setting_type(s)) {
    case CONFIG_TYPE_GROUP: return "a group";
    case CONFIG_TYPE_INT:
    case CONFIG_TYPE_INT64: return "an integer";
    case CONFIG_TYPE_FLOAT: return "a number";
    case CONFIG_TYPE_STRING: return "a string";
    case CONFIG_TYPE_BOOL: return "a boolean";
    case CONFIG_TYPE_ARRAY: return "an array";
    case CONFIG_TYPE_LIST: return "a list";
    default: return "nothing";
    }
}

/* Warns about members of group `s` not named in `known` (NULL-terminated). */
static void warn_unknown(const theme_loader *ld, const config_setting_t *s, const char *where,
                         const char *const *known)
{
    int n = config_setting_length(s);
    for (int i = 0; i < n; i++) {
        const config_setting_t *m = config_setting_get_elem(s, (unsigned)i);
        const char *name = config_setting_name(m);
        if (!name)
            continue;
        int found = 0;
        for (const char *const *k = known; *k && !found; k++)
            found = strcmp(*k, name) == 0;
        if (!found) {
            if (where)
                theme_warn(ld, line_of(m), "unknown key '%s' in %s (ignored)", name, where);
            else
                theme_warn(ld, line_of(m), "unknown key '%s' (ignored)", name);
        }
    }
}

/* Joins a parent path and a key for messages: ("bottle", "height") -> "bottle.height". */
static const char *key_path(char *buf, size_t size, const char *where, const char *key)
{
    if (where)
        snprintf(buf, size, "%s.%s", where, key);
    else
        snprintf(buf, size, "%s", key);
    return buf;
}

static int missing(const theme_loader *ld, const config_setting_t *parent, const char *where,
                   const char *key, const char *hint)
{
    char path[160];
    key_path(path, sizeof path, where, key);
    return theme_fail(ld, line_of(parent), "missing required key '%s'%s", path, hint ? hint : "");
}

/* Accepts integers and floats alike (libconfig tells 1 from 1.0; a theme author should not
   have to). Returns 0 with the value, or -1 after a type or finiteness error. */
static int number_value(const theme_loader *ld, const config_setting_t *s, const char *path,
                        const char *unit, double *out)
{
    switch (config_setting_type(s)) {
    case CONFIG_TYPE_INT: *out = config_setting_get_int(s); break;
    case CONFIG_TYPE_INT64: *out = (double)config_setting_get_int64(s); break;
    case CONFIG_TYPE_FLOAT: *out = config_setting_get_float(s); break;
    default:
        return theme_fail(ld, line_of(s), "%s must be a number%s%s%s, got %s", path,
                          unit[0] ? " (" : "", unit, unit[0] ? ")" : "", type_name(s));
    }
    if (!isfinite(*out))
        return theme_fail(ld, line_of(s), "%s must be a finite number", path);
    return 0;
}

static int check_range(const theme_loader *ld, const config_setting_t *s, const char *path,
                       double v, double min, double max, const char *unit)
{
    if (v < min || v > max)
        return theme_fail(ld, line_of(s), "%s must be between %g and %g%s%s, got %g", path, min,
                          max, unit[0] ? " " : "", unit, v);
    return 0;
}

/* Optional or required number in [min, max]. Returns 1 if set, 0 if absent, -1 on error. */
static int get_number(const theme_loader *ld, const config_setting_t *parent, const char *where,
                      const char *key, int required, double min, double max, const char *unit,
                      double *out)
{
    char path[160];
    key_path(path, sizeof path, where, key);
    const config_setting_t *s = config_setting_get_member(parent, key);
    if (!s)
        return required ? missing(ld, parent, where, key, NULL) : 0;
    double v;
    if (number_value(ld, s, path, unit, &v) < 0 || check_range(ld, s, path, v, min, max, unit) < 0)
        return -1;
    *out = v;
    return 1;
}

/* Optional or required string that must fit `size` (with its NUL). 1 / 0 / -1 as above. */
static int get_string(const theme_loader *ld, const config_setting_t *parent, const char *where,
                      const char *key, int required, char *out, size_t size,
                      const config_setting_t **setting)
{
    char path[160];
    key_path(path, sizeof path, where, key);
    const config_setting_t *s = config_setting_get_member(parent, key);
    if (setting)
        *setting = s;
    if (!s)
        return required ? missing(ld, parent, where, key, NULL) : 0;
    if (config_setting_type(s) != CONFIG_TYPE_STRING)
        return theme_fail(ld, line_of(s), "%s must be a string, got %s", path, type_name(s));
    const char *v = config_setting_get_string(s);
    size_t n = v ? strlen(v) : 0;
    if (n >= size)
        return theme_fail(ld, line_of(s), "%s is too long (%zu bytes, at most %zu)", path, n,
                          size - 1);
    /* Theme strings reach the terminal (--list-themes, messages): an escape sequence there
       could rewrite what the user sees. */
    for (size_t i = 0; i < n; i++) {
        unsigned char c = (unsigned char)v[i];
        if (c < 0x20 || c == 0x7f)
            return theme_fail(ld, line_of(s),
                              "%s has a control character (byte 0x%02x at %zu): only printable "
                              "text", path, c, i + 1);
    }
    memcpy(out, v ? v : "", n + 1);
    return 1;
}

static int get_group(const theme_loader *ld, const config_setting_t *parent, const char *key,
                     int required, const char *shape, const config_setting_t **out)
{
    const config_setting_t *s = config_setting_get_member(parent, key);
    *out = NULL;
    if (!s)
        return required ? missing(ld, parent, NULL, key, NULL) : 0;
    if (!config_setting_is_group(s))
        return theme_fail(ld, line_of(s), "%s must be a group %s, got %s", key, shape,
                          type_name(s));
    *out = s;
    return 1;
}

/* Coefficient list c0..cN: an array [..], a list (..) or one number (a constant). */
static int get_poly(const theme_loader *ld, const config_setting_t *s, const char *path,
                    double *coeff, int *degree)
{
    memset(coeff, 0, sizeof(double) * (LAVA_BOTTLE_MAX_DEGREE + 1));
    if (config_setting_is_number(s)) {
        *degree = 0;
        return number_value(ld, s, path, "cm", &coeff[0]);
    }
    if (!config_setting_is_array(s) && !config_setting_is_list(s))
        return theme_fail(ld, line_of(s), "%s must be a list of polynomial coefficients [c0, c1, "
                          "...] (cm), got %s", path, type_name(s));
    int n = config_setting_length(s);
    if (n < 1)
        return theme_fail(ld, line_of(s), "%s must have at least one coefficient", path);
    if (n > LAVA_BOTTLE_MAX_DEGREE + 1)
        return theme_fail(ld, line_of(s), "%s has %d coefficients, at most %d (degree %d)", path, n,
                          LAVA_BOTTLE_MAX_DEGREE + 1, LAVA_BOTTLE_MAX_DEGREE);
    for (int i = 0; i < n; i++) {
        const config_setting_t *e = config_setting_get_elem(s, (unsigned)i);
        char epath[192];
        snprintf(epath, sizeof epath, "%s[%d]", path, i);
        if (number_value(ld, e, epath, "cm", &coeff[i]) < 0 ||
            check_range(ld, e, epath, coeff[i], -COEFF_ABS_MAX, COEFF_ABS_MAX, "") < 0)
            return -1;
    }
    *degree = n - 1;
    return 0;
}

static int get_colour(const theme_loader *ld, const config_setting_t *group, const char *key,
                      lava_rgb *out)
{
    const config_setting_t *s = config_setting_get_member(group, key);
    if (!s)
        return 0;
    const char *v = config_setting_type(s) == CONFIG_TYPE_STRING ? config_setting_get_string(s)
                                                                 : NULL;
    if (!v)
        return theme_fail(ld, line_of(s), "colours.%s must be a string \"#rrggbb\", got %s", key,
                          type_name(s));
    int ok = v[0] == '#' && strlen(v) == 7;
    for (int i = 1; ok && i < 7; i++)
        ok = isxdigit((unsigned char)v[i]) != 0;
    if (!ok)
        return theme_fail(ld, line_of(s), "colours.%s must be a string \"#rrggbb\" (six hex "
                          "digits), got \"%.40s\"", key, v);
    unsigned long x = strtoul(v + 1, NULL, 16);
    out->r = (float)((x >> 16) & 0xff) / 255.0f;
    out->g = (float)((x >> 8) & 0xff) / 255.0f;
    out->b = (float)(x & 0xff) / 255.0f;
    return 1;
}

/* Backend and parameter group names become file names and --set prefixes: keep them tame. */
static int is_backend_name(const char *s)
{
    if (!s[0])
        return 0;
    for (const char *p = s; *p; p++)
        if (!isalnum((unsigned char)*p) && *p != '_' && *p != '-')
            return 0;
    return 1;
}

/* ---- Theme parts ------------------------------------------------------------------------ */

static const char *const top_keys[] = { "name", "description", "bottle", "base", "cap",
                                        "coil", "colours", "optics", "wax", "bulb", "room",
                                        "backend", "parameters", NULL };
static const char *const bottle_keys[] = { "height", "radius", "glass_thickness", NULL };
static const char *const section_keys[] = { "shape", "height", "bottom", "top", "radius",
                                            NULL };
static const char *const colour_keys[] = { "wax", "wax_hot", "liquid", "glass", "base", "cap",
                                           "background", "light", "coil", "glass_opacity",
                                           "liquid_opacity", NULL };
static const char *const optics_keys[] = { "liquid_index", "wax_light_depth", NULL };
static const char *const coil_keys[] = { "turns", "radius", "height", "wire", NULL };
static const char *const wax_keys[] = { "amount", NULL };
static const char *const bulb_keys[] = { "power", NULL };
static const char *const room_keys[] = { "temperature", NULL };

static int parse_bottle(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    const config_setting_t *g;
    if (get_group(ld, root, "bottle", 1, "{ height = ...; radius = [...]; }", &g) < 0)
        return -1;
    warn_unknown(ld, g, "bottle", bottle_keys);
    lava_bottle *b = &t->bottle;
    if (get_number(ld, g, "bottle", "height", 1, BOTTLE_HEIGHT_MIN, BOTTLE_HEIGHT_MAX, "cm",
                   &b->height) < 0)
        return -1;
    const config_setting_t *r = config_setting_get_member(g, "radius");
    if (!r)
        return missing(ld, g, "bottle", "radius", " (coefficients c0..cN of t = y/height, cm)");
    if (get_poly(ld, r, "bottle.radius", b->coeff, &b->degree) < 0)
        return -1;
    theme_poly_extremes e = lava_theme_poly_scan(b->coeff, b->degree, BOTTLE_RADIUS_MIN);
    if (e.t_below >= 0.0)
        return theme_fail(ld, line_of(r), "bottle.radius must be at least %g cm over the whole "
                          "height, but falls below it at y = %.3g cm (t = %.3g), down to %.3g cm "
                          "at y = %.3g cm", BOTTLE_RADIUS_MIN, e.t_below * b->height, e.t_below,
                          e.min, e.t_min * b->height);
    if (e.max > BOTTLE_RADIUS_MAX)
        return theme_fail(ld, line_of(r), "bottle.radius must stay at most %g cm, but r = %.4g "
                          "cm at y = %.3g cm (t = %.3g)", BOTTLE_RADIUS_MAX, e.max,
                          e.t_max * b->height, e.t_max);
    b->min_radius = e.min;
    b->max_radius = e.max;
    t->glass_thickness = GLASS_DEFAULT;
    if (get_number(ld, g, "bottle", "glass_thickness", 0, GLASS_MIN, GLASS_MAX, "cm",
                   &t->glass_thickness) < 0)
        return -1;
    return 0;
}

static int parse_section(const theme_loader *ld, const config_setting_t *s, const char *where,
                         lava_section *out)
{
    static const struct { const char *name; lava_section_shape shape; } shapes[] = {
        { "cone", LAVA_SECTION_CONE }, { "cylinder", LAVA_SECTION_CYLINDER },
        { "disc", LAVA_SECTION_DISC }, { "curve", LAVA_SECTION_CURVE },
    };
    if (!config_setting_is_group(s))
        return theme_fail(ld, line_of(s), "%s must be a group { shape = \"cone\"; height = ...; "
                          "bottom = ...; top = ...; }, got %s", where, type_name(s));
    warn_unknown(ld, s, where, section_keys);
    memset(out, 0, sizeof *out);

    char shape[32];
    const config_setting_t *ss;
    char path[160];
    if (get_string(ld, s, where, "shape", 1, shape, sizeof shape, &ss) < 0) {
        /* An overlong shape is still just a wrong shape: say which ones exist. */
        if (ss && config_setting_type(ss) == CONFIG_TYPE_STRING)
            return theme_fail(ld, line_of(ss), "%s must be one of \"cone\", \"cylinder\", "
                              "\"disc\", \"curve\"", key_path(path, sizeof path, where, "shape"));
        return -1;
    }
    size_t k = 0;
    while (k < sizeof shapes / sizeof shapes[0] && strcmp(shapes[k].name, shape) != 0)
        k++;
    if (k == sizeof shapes / sizeof shapes[0])
        return theme_fail(ld, line_of(ss), "%s must be one of \"cone\", \"cylinder\", \"disc\", "
                          "\"curve\", got \"%s\"", key_path(path, sizeof path, where, "shape"),
                          shape);
    out->shape = shapes[k].shape;

    if (get_number(ld, s, where, "height", 1, SECTION_HEIGHT_MIN, SECTION_HEIGHT_MAX, "cm",
                   &out->height) < 0)
        return -1;

    const config_setting_t *top = config_setting_get_member(s, "top");
    const config_setting_t *bottom = config_setting_get_member(s, "bottom");
    const config_setting_t *radius = config_setting_get_member(s, "radius");
    switch (out->shape) {
    case LAVA_SECTION_CONE:
        if (get_number(ld, s, where, "bottom", 1, 0.0, SECTION_RADIUS_MAX, "cm",
                       &out->bottom) < 0 ||
            get_number(ld, s, where, "top", 1, 0.0, SECTION_RADIUS_MAX, "cm", &out->top) < 0)
            return -1;
        break;
    case LAVA_SECTION_CYLINDER:
    case LAVA_SECTION_DISC:
        if (get_number(ld, s, where, "bottom", 1, 0.0, SECTION_RADIUS_MAX, "cm",
                       &out->bottom) < 0)
            return -1;
        if (top)
            theme_warn(ld, line_of(top), "%s.top is not used by a %s, whose radius is 'bottom' "
                       "(ignored)", where, shape);
        out->top = out->bottom;
        break;
    case LAVA_SECTION_CURVE: {
        if (!radius)
            return missing(ld, s, where, "radius", " (a curve needs coefficients c0..cN of "
                           "s in [0, 1], cm)");
        key_path(path, sizeof path, where, "radius");
        if (get_poly(ld, radius, path, out->coeff, &out->degree) < 0)
            return -1;
        theme_poly_extremes e = lava_theme_poly_scan(out->coeff, out->degree, 0.0);
        if (e.t_below >= 0.0)
            return theme_fail(ld, line_of(radius), "%s must not be negative over the section, but "
                              "r = %.3g cm at s = %.3g", path,
                              lava_theme_poly_eval(out->coeff, out->degree, e.t_below), e.t_below);
        if (e.max > SECTION_RADIUS_MAX)
            return theme_fail(ld, line_of(radius), "%s must stay at most %g cm, but r = %.4g cm at "
                              "s = %.3g", path, SECTION_RADIUS_MAX, e.max, e.t_max);
        if (bottom || top)
            theme_warn(ld, line_of(bottom ? bottom : top), "%s: a curve takes its radii from "
                       "'radius'; bottom and top are ignored", where);
        out->bottom = lava_theme_poly_eval(out->coeff, out->degree, 0.0);
        out->top = lava_theme_poly_eval(out->coeff, out->degree, 1.0);
        break;
    }
    }
    if (radius && out->shape != LAVA_SECTION_CURVE)
        theme_warn(ld, line_of(radius), "%s.radius is only used by a curve (ignored)", where);
    if (out->shape != LAVA_SECTION_CURVE)
        out->coeff[0] = out->bottom;
    return 0;
}

/* Fills a default profile when the key is absent; returns 1 then, 0 if read, -1 on error. */
static int parse_sections(const theme_loader *ld, const config_setting_t *root, const char *key,
                          lava_section *out, int *count)
{
    *count = 0;
    const config_setting_t *s = config_setting_get_member(root, key);
    if (!s)
        return 1;
    if (!config_setting_is_list(s) && !(config_setting_is_array(s) &&
                                        config_setting_length(s) == 0))
        return theme_fail(ld, line_of(s), "%s must be a list of sections ( { shape = \"cone\"; "
                          "height = ...; bottom = ...; top = ...; }, ... ), got %s", key,
                          type_name(s));
    int n = config_setting_length(s);
    if (n > LAVA_THEME_MAX_SECTIONS)
        return theme_fail(ld, line_of(config_setting_get_elem(s, LAVA_THEME_MAX_SECTIONS)),
                          "%s has too many sections (%d, at most %d)", key, n,
                          LAVA_THEME_MAX_SECTIONS);
    for (int i = 0; i < n; i++) {
        char where[32];
        snprintf(where, sizeof where, "%s[%d]", key, i + 1);
        if (parse_section(ld, config_setting_get_elem(s, (unsigned)i), where, &out[i]) < 0)
            return -1;
    }
    *count = n;
    return 0;
}

static double min_d(double a, double b) { return a < b ? a : b; }

/* A plain lamp for themes that leave base or cap out: a cone flaring down to the table, and
   a cone narrowing over the glass's top. */
static void default_base(lava_theme *t)
{
    double r0 = lava_bottle_radius(&t->bottle, 0.0) + t->glass_thickness;
    lava_section *s = &t->base[0];
    memset(s, 0, sizeof *s);
    s->shape = LAVA_SECTION_CONE;
    s->height = 0.3 * t->bottle.height;
    s->bottom = min_d(1.6 * r0, SECTION_RADIUS_MAX);
    s->top = min_d(r0, SECTION_RADIUS_MAX);
    s->coeff[0] = s->bottom;
    t->base_count = 1;
}

static void default_cap(lava_theme *t)
{
    double r1 = lava_bottle_radius(&t->bottle, t->bottle.height) + t->glass_thickness;
    lava_section *s = &t->cap[0];
    memset(s, 0, sizeof *s);
    s->shape = LAVA_SECTION_CONE;
    s->height = 0.12 * t->bottle.height;
    s->bottom = min_d(r1, SECTION_RADIUS_MAX);
    s->top = min_d(0.6 * r1, SECTION_RADIUS_MAX);
    s->coeff[0] = s->bottom;
    t->cap_count = 1;
}

static lava_rgb rgb_hex(unsigned x)
{
    lava_rgb c = { (float)((x >> 16) & 0xff) / 255.0f, (float)((x >> 8) & 0xff) / 255.0f,
                   (float)(x & 0xff) / 255.0f };
    return c;
}

static int parse_colours(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    t->wax = rgb_hex(0xd8261c);
    t->liquid = rgb_hex(0xf3d36b);
    t->glass = rgb_hex(0xffffff);
    t->base_colour = rgb_hex(0x9aa0a6);
    t->background = rgb_hex(0x101018);
    t->light = rgb_hex(0xfff2d0);
    t->coil_colour = rgb_hex(0x8d9196);   /* steel */
    t->glass_opacity = GLASS_OPACITY_DEFAULT;
    t->liquid_opacity = LIQUID_OPACITY_DEFAULT;
    const config_setting_t *g;
    if (get_group(ld, root, "colours", 0, "{ wax = \"#rrggbb\"; ... }", &g) < 0)
        return -1;
    int have_hot = 0, have_cap = 0;
    if (g) {
        warn_unknown(ld, g, "colours", colour_keys);
        if (get_colour(ld, g, "wax", &t->wax) < 0 ||
            (have_hot = get_colour(ld, g, "wax_hot", &t->wax_hot)) < 0 ||
            get_colour(ld, g, "liquid", &t->liquid) < 0 ||
            get_colour(ld, g, "glass", &t->glass) < 0 ||
            get_colour(ld, g, "base", &t->base_colour) < 0 ||
            (have_cap = get_colour(ld, g, "cap", &t->cap_colour)) < 0 ||
            get_colour(ld, g, "background", &t->background) < 0 ||
            get_colour(ld, g, "light", &t->light) < 0 ||
            get_colour(ld, g, "coil", &t->coil_colour) < 0)
            return -1;
        if (get_number(ld, g, "colours", "glass_opacity", 0, 0.0, 1.0, "",
                       &t->glass_opacity) < 0 ||
            get_number(ld, g, "colours", "liquid_opacity", 0, 0.0, 1.0, "",
                       &t->liquid_opacity) < 0)
            return -1;
    }
    if (!have_hot) {
        /* Hot wax glows: the wax colour 40% of the way to a warm white. */
        t->wax_hot.r = t->wax.r + 0.4f * (1.0f - t->wax.r);
        t->wax_hot.g = t->wax.g + 0.4f * (0.92f - t->wax.g);
        t->wax_hot.b = t->wax.b + 0.4f * (0.75f - t->wax.b);
    }
    if (!have_cap)
        t->cap_colour = t->base_colour;
    return 0;
}

static int parse_simple_group(const theme_loader *ld, const config_setting_t *root,
                              const char *name, const char *const *keys, const char *key,
                              double min, double max, const char *unit, double *out)
{
    const config_setting_t *g;
    char shape[64];
    snprintf(shape, sizeof shape, "{ %s = ...; }", key);
    if (get_group(ld, root, name, 0, shape, &g) < 0)
        return -1;
    if (!g)
        return 0;
    warn_unknown(ld, g, name, keys);
    return get_number(ld, g, name, key, 0, min, max, unit, out) < 0 ? -1 : 0;
}

static int parse_optics(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    t->liquid_index = LIQUID_INDEX_DEFAULT;
    t->wax_light_depth = WAX_LIGHT_DEPTH_DEFAULT;
    const config_setting_t *g;
    if (get_group(ld, root, "optics", 0, "{ liquid_index = ...; wax_light_depth = ...; }",
                  &g) < 0)
        return -1;
    if (!g)
        return 0;
    warn_unknown(ld, g, "optics", optics_keys);
    if (get_number(ld, g, "optics", "liquid_index", 0, LIQUID_INDEX_MIN, LIQUID_INDEX_MAX, "",
                   &t->liquid_index) < 0 ||
        get_number(ld, g, "optics", "wax_light_depth", 0, WAX_LIGHT_DEPTH_MIN,
                   WAX_LIGHT_DEPTH_MAX, "cm", &t->wax_light_depth) < 0)
        return -1;
    return 0;
}

/* After the bottle: the coil must stand inside it. */
static int parse_coil(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    memset(&t->coil, 0, sizeof t->coil);
    const config_setting_t *g;
    if (get_group(ld, root, "coil", 0, "{ turns = ...; radius = ...; height = ...; wire = ...; }",
                  &g) < 0)
        return -1;
    if (!g)
        return 0;
    warn_unknown(ld, g, "coil", coil_keys);
    double bottom = lava_bottle_radius(&t->bottle, 0.0), h = t->bottle.height;
    lava_coil c = { COIL_TURNS_DEFAULT, COIL_RADIUS_DEFAULT * bottom, COIL_HEIGHT_DEFAULT * h,
                    COIL_WIRE_DEFAULT };
    if (get_number(ld, g, "coil", "turns", 0, COIL_TURNS_MIN, COIL_TURNS_MAX, "", &c.turns) < 0 ||
        get_number(ld, g, "coil", "wire", 0, COIL_WIRE_MIN, COIL_WIRE_MAX, "cm", &c.wire) < 0)
        return -1;
    /* Inside the glass at the bottom (the wire's width from it) and in its lower half. */
    double widest = bottom - 2.0 * c.wire;
    if (!(widest > c.wire))
        return theme_fail(ld, line_of(g), "coil.wire %g cm is too thick for the bottle's bottom "
                          "radius %g cm", c.wire, bottom);
    if (c.radius > widest)
        c.radius = widest;
    if (get_number(ld, g, "coil", "radius", 0, c.wire, widest, "cm", &c.radius) < 0 ||
        get_number(ld, g, "coil", "height", 0, 0.0, COIL_HEIGHT_MAX * h, "cm", &c.height) < 0)
        return -1;
    t->coil = c;
    return 0;
}

static int parse_backend(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    const config_setting_t *s;
    snprintf(t->backend, sizeof t->backend, "%s", DEFAULT_BACKEND);
    int r = get_string(ld, root, NULL, "backend", 0, t->backend, sizeof t->backend, &s);
    if (r < 0)
        return -1;
    if (r > 0 && !is_backend_name(t->backend))
        return theme_fail(ld, line_of(s), "backend must be a backend name (letters, digits, '_', "
                          "'-'), got \"%s\"", t->backend);
    return 0;
}

/* Backend parameters are kept as written: which keys exist, and their ranges, only the
   backend's descriptor knows, and it is checked against that once the backend is loaded. */
static int parse_parameters(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    const config_setting_t *g;
    t->group_count = 0;
    if (get_group(ld, root, "parameters", 0, "{ BACKEND = { key = number; ... }; ... }", &g) < 0)
        return -1;
    if (!g)
        return 0;
    int n = config_setting_length(g);
    if (n > LAVA_THEME_MAX_GROUPS)
        return theme_fail(ld, line_of(config_setting_get_elem(g, LAVA_THEME_MAX_GROUPS)),
                          "parameters has too many backend groups (%d, at most %d)", n,
                          LAVA_THEME_MAX_GROUPS);
    for (int i = 0; i < n; i++) {
        const config_setting_t *bg = config_setting_get_elem(g, (unsigned)i);
        const char *bname = config_setting_name(bg);
        lava_theme_group *out = &t->groups[i];
        memset(out, 0, sizeof *out);
        if (!bname || strlen(bname) >= sizeof out->backend || !is_backend_name(bname))
            return theme_fail(ld, line_of(bg), "parameters: '%.80s' is not a backend name "
                              "(letters, digits, '_', '-'; at most %zu characters)",
                              bname ? bname : "", sizeof out->backend - 1);
        if (!config_setting_is_group(bg))
            return theme_fail(ld, line_of(bg), "parameters.%s must be a group { key = number; "
                              "... }, got %s", bname, type_name(bg));
        snprintf(out->backend, sizeof out->backend, "%s", bname);
        out->line = line_of(bg);
        int pn = config_setting_length(bg);
        if (pn > LAVA_THEME_MAX_GROUP_PARAMS)
            return theme_fail(ld, line_of(config_setting_get_elem(bg, LAVA_THEME_MAX_GROUP_PARAMS)),
                              "parameters.%s has too many parameters (%d, at most %d)", bname, pn,
                              LAVA_THEME_MAX_GROUP_PARAMS);
        for (int j = 0; j < pn; j++) {
            const config_setting_t *p = config_setting_get_elem(bg, (unsigned)j);
            const char *key = config_setting_name(p);
            lava_theme_param *param = &out->params[j];
            char path[192];
            snprintf(path, sizeof path, "parameters.%s.%.80s", bname, key ? key : "");
            if (!key || strlen(key) >= sizeof param->key)
                return theme_fail(ld, line_of(p), "%s: parameter name too long (at most %zu "
                                  "characters)", path, sizeof param->key - 1);
            if (config_setting_type(p) == CONFIG_TYPE_BOOL) {
                /* For the descriptor's boolean parameters. */
                param->value = config_setting_get_bool(p) ? 1.0 : 0.0;
            } else if (number_value(ld, p, path, "", &param->value) < 0) {
                return -1;
            }
            snprintf(param->key, sizeof param->key, "%s", key);
            param->line = line_of(p);
        }
        out->param_count = pn;
        t->group_count = i + 1;
    }
    return 0;
}

int lava_theme_parse(const theme_loader *ld, const config_setting_t *root, lava_theme *t)
{
    warn_unknown(ld, root, NULL, top_keys);
    const config_setting_t *s;
    if (get_string(ld, root, NULL, "name", 1, t->name, sizeof t->name, &s) < 0)
        return -1;
    if (!t->name[0])
        return theme_fail(ld, line_of(s), "name must not be empty");
    if (get_string(ld, root, NULL, "description", 0, t->description, sizeof t->description,
                   NULL) < 0)
        return -1;
    if (parse_bottle(ld, root, t) < 0)
        return -1;
    int r = parse_sections(ld, root, "base", t->base, &t->base_count);
    if (r < 0)
        return -1;
    if (r > 0)
        default_base(t);
    r = parse_sections(ld, root, "cap", t->cap, &t->cap_count);
    if (r < 0)
        return -1;
    if (r > 0)
        default_cap(t);
    if (parse_coil(ld, root, t) < 0 || parse_colours(ld, root, t) < 0 ||
        parse_optics(ld, root, t) < 0)
        return -1;
    t->wax_fraction = WAX_DEFAULT;
    if (parse_simple_group(ld, root, "wax", wax_keys, "amount", WAX_MIN, WAX_MAX, "",
                           &t->wax_fraction) < 0)
        return -1;
    t->bulb_power = BULB_DEFAULT;
    if (parse_simple_group(ld, root, "bulb", bulb_keys, "power", BULB_MIN, BULB_MAX, "W",
                           &t->bulb_power) < 0)
        return -1;
    t->room_temperature = ROOM_DEFAULT;
    if (parse_simple_group(ld, root, "room", room_keys, "temperature", ROOM_MIN, ROOM_MAX, "C",
                           &t->room_temperature) < 0)
        return -1;
    if (parse_backend(ld, root, t) < 0 || parse_parameters(ld, root, t) < 0)
        return -1;
    return 0;
}
