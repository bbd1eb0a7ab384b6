/* Command-line parsing with getopt_long, made from one option table (lava_cli_options; the
   help is made from it in cli_help.c). Values are checked here (ranges, formats); backend
   parameters are only collected, since their ranges are known once the backend is loaded. */
#include "cli.h"
#include "raytrace.h"
#include "scene.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

#include "lavalamp/error.h"

/* getopt_long's value for each option without a letter (the letters are their own). */
enum {
    OPT_THEME = 256, OPT_LIST_THEMES, OPT_BACKEND, OPT_LIST_BACKENDS, OPT_XSS_ADD, OPT_BACKEND_DIR, OPT_SET,
    OPT_SEED, OPT_WINDOW, OPT_FULLSCREEN, OPT_GEOMETRY, OPT_HEADLESS, OPT_FRAMES, OPT_SIZE,
    OPT_OUTPUT, OPT_FPS, OPT_TIME_SCALE, OPT_DIAGNOSTICS, OPT_RATE, OPT_STATS,
    OPT_ROOT, OPT_WINDOW_ID, OPT_SAVER, OPT_WIDGET, OPT_ON_TOP, OPT_DELAY, OPT_INSTALL,
    OPT_VISUAL, OPT_MONO, OPT_QUALITY, OPT_DISPLAY, OPT_COUNT, OPT_AMOUNT, OPT_LOOK,
    OPT_START, OPT_MONITOR, OPT_SAMPLES, OPT_THREADS
};

/* The parse in progress, handed to each option's handler. */
struct lava_cli_state {
    lava_options *opt;
    int mode_given;       /* a mode option was given (else --saver means fullscreen) */
    char *err;
    size_t n;
};

static const char *const lava_cli_quality_names[LAVA_QUALITY_COUNT] = {
    "low", "medium", "high", "ultra"
};

static const char *const lava_cli_look_names[LAVA_LOOK_COUNT] = { "plain", "lit", "full" };

/* The seed report's single-letter flags, kept as shorthands for --set: the surface's own
   keys, or the backend parameter playing a role (key NULL). */
static const struct {
    char letter;
    const char *key;
    lava_param_role role;
} lava_cli_shorthands[] = {
    {'B', NULL, LAVA_ROLE_BOND_STRENGTH}, {'D', NULL, LAVA_ROLE_SPLIT_DISTANCE},
    {'G', "grid_cell", 0}, {'P', NULL, LAVA_ROLE_AMOUNT}, {'T', "iso_threshold", 0},
};

int lava_cli_parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    /* ERANGE also flags underflow: 1e-310 is a number, only too small to matter. */
    if (end == s || *end != '\0' || (errno == ERANGE && fabs(v) >= 1.0) || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int lava_cli_parse_long(const char *s, long *out)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE)
        return -1;
    *out = v;
    return 0;
}

/* "WxH" with both in [16, 16384]; returns the rest of the string in *rest. */
static int lava_cli_parse_size(const char *s, int *w, int *h, const char **rest)
{
    char *end;
    if (!isdigit((unsigned char)s[0]))
        return -1;
    long a = strtol(s, &end, 10);
    if (*end != 'x' && *end != 'X')
        return -1;
    const char *p = end + 1;
    if (!isdigit((unsigned char)p[0]))
        return -1;
    long b = strtol(p, &end, 10);
    if (a < 16 || a > 16384 || b < 16 || b > 16384)
        return -1;
    *w = (int)a;
    *h = (int)b;
    *rest = end;
    return 0;
}

/* "+X+Y" (or with '-') after a geometry size. */
static int lava_cli_parse_position(const char *s, int *x, int *y)
{
    char *end;
    if ((s[0] != '+' && s[0] != '-') || !isdigit((unsigned char)s[1]))
        return -1;
    long a = strtol(s, &end, 10);
    if ((end[0] != '+' && end[0] != '-') || !isdigit((unsigned char)end[1]))
        return -1;
    long b = strtol(end, &end, 10);
    if (*end != '\0' || a < -100000 || a > 100000 || b < -100000 || b > 100000)
        return -1;
    *x = (int)a;
    *y = (int)b;
    return 0;
}

int lava_cli_window_id(const char *s, unsigned long *id)
{
    if (!s || !isdigit((unsigned char)s[0]))
        return -1;
    int hex = s[0] == '0' && (s[1] == 'x' || s[1] == 'X');
    if (hex && !isxdigit((unsigned char)s[2]))
        return -1;
    char *end;
    errno = 0;
    unsigned long long v = strtoull(s, &end, hex ? 16 : 10);
    /* X resource ids are 29 bits; anything past 32 is not a window. */
    if (*end != '\0' || errno == ERANGE || v == 0 || v > 0xffffffffULL)
        return -1;
    *id = (unsigned long)v;
    return 0;
}

const char *lava_cli_look_name(int look)
{
    return look >= 0 && look < LAVA_LOOK_COUNT ? lava_cli_look_names[look] : "auto";
}

/* What --look TIER-EFFECT can leave out, and the least look that has it. */
static const struct {
    const char *name;
    unsigned effect;
    int look;
} look_effects[LAVA_EFFECT_COUNT] = {
    {"lens", LAVA_EFFECT_LENS, LAVA_LOOK_LIT},
    {"room", LAVA_EFFECT_ROOM, LAVA_LOOK_LIT},
    {"liquid", LAVA_EFFECT_LIQUID, LAVA_LOOK_FULL},
    {"bloom", LAVA_EFFECT_BLOOM, LAVA_LOOK_FULL},
};

void lava_cli_look_describe(int look, unsigned off, char *out, size_t size)
{
    size_t used = (size_t)snprintf(out, size, "%s", lava_cli_look_name(look));
    for (int i = 0; i < LAVA_EFFECT_COUNT && used < size; i++)
        if (off & look_effects[i].effect)
            used += (size_t)snprintf(out + used, size - used, "-%s", look_effects[i].name);
}

/* --look TIER[-EFFECT...]: a look, and the effects of it left out. */
static int parse_look(const char *arg, lava_options *opt, char *err, size_t n)
{
    if (strcmp(arg, LAVA_CLI_LOOK_RAYTRACE_NAME) == 0) {
        opt->raytrace = 1;
        return 0;
    }
    opt->raytrace = 0;
    size_t tier_len = strcspn(arg, "-");
    int look = -1;
    for (int i = 0; i < LAVA_LOOK_COUNT; i++)
        if (strlen(lava_cli_look_names[i]) == tier_len &&
            strncmp(arg, lava_cli_look_names[i], tier_len) == 0)
            look = i;
    if (look < 0)
        return lava_fail(err, n, "--look %s: expected plain, lit or full, then any of -lens, "
                         "-room (lit, full), -liquid, -bloom (full); or raytrace (headless)", arg);
    unsigned off = 0;
    for (const char *p = arg + tier_len; *p == '-';) {
        p++;
        size_t len = strcspn(p, "-");
        int found = -1;
        for (int i = 0; i < LAVA_EFFECT_COUNT; i++)
            if (strlen(look_effects[i].name) == len && strncmp(p, look_effects[i].name, len) == 0)
                found = i;
        if (found < 0)
            return lava_fail(err, n, "--look %s: '%.*s' is not an effect (lens, room, liquid, "
                             "bloom)", arg, (int)len, p);
        if (look < look_effects[found].look)
            return lava_fail(err, n, "--look %s: the %s look has no %s (%s and up have)", arg,
                             lava_cli_look_names[look], look_effects[found].name,
                             lava_cli_look_names[look_effects[found].look]);
        off |= look_effects[found].effect;
        p += len;
    }
    opt->look = look;
    opt->look_off = off;
    return 0;
}

const char *lava_cli_quality_name(lava_quality q)
{
    return (unsigned)q < LAVA_QUALITY_COUNT ? lava_cli_quality_names[q] : "default";
}

/* A --set (or -G, -T) of key to value, both checked: key a-z 0-9 _, value a number. */
static int lava_cli_add_setting(lava_options *opt, const char *key, size_t key_len,
                                const char *value, const char *origin, char *err, size_t n)
{
    if (opt->set_count >= LAVA_CLI_MAX_SETS)
        return lava_fail(err, n, "%s: too many parameter settings (at most %d)", origin,
                         LAVA_CLI_MAX_SETS);
    lava_setting *s = &opt->sets[opt->set_count];
    if (key_len == 0 || key_len >= sizeof s->key)
        return lava_fail(err, n, "%s: expected KEY=VALUE with a key of 1 to %zu characters",
                         origin, sizeof s->key - 1);
    for (size_t i = 0; i < key_len; i++)
        if (!(islower((unsigned char)key[i]) || isdigit((unsigned char)key[i]) || key[i] == '_'))
            return lava_fail(err, n, "%s: a parameter key has only a-z, 0-9 and _", origin);
    if (value[0] == '\0' || strlen(value) >= sizeof s->value)
        return lava_fail(err, n, "%s: expected a value of 1 to %zu characters", origin,
                         sizeof s->value - 1);
    double unused;
    if (lava_cli_parse_double(value, &unused) != 0)
        return lava_fail(err, n, "%s: '%s' is not a number", origin, value);
    memcpy(s->key, key, key_len);
    s->key[key_len] = '\0';
    snprintf(s->value, sizeof s->value, "%s", value);
    snprintf(s->origin, sizeof s->origin, "%s", origin);
    s->by_role = 0;
    s->clamp = 0;
    opt->set_count++;
    return 0;
}

/* A setting of whichever parameter plays `role` in the backend (-B -D -P). */
static int lava_cli_add_role_setting(lava_options *opt, lava_param_role role,
                                     const char *value, const char *origin, char *err, size_t n)
{
    /* Any valid key passes lava_cli_add_setting's checks; the key is then cleared for the role. */
    if (lava_cli_add_setting(opt, "role", 4, value, origin, err, n) != 0)
        return -1;
    lava_setting *s = &opt->sets[opt->set_count - 1];
    s->key[0] = '\0';
    s->by_role = 1;
    s->role = role;
    return 0;
}

/* Widest %0Nd: a long has at most 20 characters, so wider only pads with zeros. */
#define LAVA_CLI_OUTPUT_WIDTH_MAX 20

/* Reads the N of a %0Nd at *p (which points past the '%'), saturating so that a long run of
   digits cannot overflow; returns a value above LAVA_CLI_OUTPUT_WIDTH_MAX for any too-wide
   field. */
static int lava_cli_output_width(const char **p)
{
    int width = 0;
    if (**p == '0')
        while (isdigit((unsigned char)**p)) {
            if (width <= LAVA_CLI_OUTPUT_WIDTH_MAX)
                width = width * 10 + (**p - '0');
            (*p)++;
        }
    return width;
}

int lava_cli_output_conversions(const char *pattern)
{
    int conversions = 0;
    for (const char *p = pattern; *p; p++) {
        if (*p != '%')
            continue;
        p++;
        if (*p == '%')
            continue;
        /* Same rule as lava_cli_output_name, so the parser never accepts a pattern that
           fails only once the first frame is written. */
        if (lava_cli_output_width(&p) > LAVA_CLI_OUTPUT_WIDTH_MAX || *p != 'd')
            return -1;
        conversions++;
    }
    return conversions;
}

int lava_cli_output_name(const char *pattern, long frame, char *out, size_t out_size)
{
    size_t o = 0;
    for (const char *p = pattern; *p; p++) {
        char piece[32];
        const char *text = piece;
        size_t len;
        if (*p != '%') {
            piece[0] = *p;
            len = 1;
        } else if (p[1] == '%') {
            piece[0] = '%';
            len = 1;
            p++;
        } else {
            p++;
            int width = lava_cli_output_width(&p);
            if (*p != 'd' || width > LAVA_CLI_OUTPUT_WIDTH_MAX)
                return -1;
            int k = snprintf(piece, sizeof piece, "%0*ld", width, frame);
            if (k < 0)
                return -1;
            len = (size_t)k;
        }
        if (o + len >= out_size)
            return -1;
        memcpy(out + o, text, len);
        o += len;
    }
    if (o >= out_size)
        return -1;
    out[o] = '\0';
    return 0;
}

static int lava_cli_ends_with_png(const char *s)
{
    size_t n = strlen(s);
    return n > 4 && strcasecmp(s + n - 4, ".png") == 0;
}

/* ---- One handler per group of options; each switches on the option's id. ---------------- */

/* Options that only switch something on. */
static int lava_cli_flag(struct lava_cli_state *st, const lava_cli_option *o, const char *arg)
{
    (void)arg;
    lava_options *opt = st->opt;
    switch (o->id) {
    case 'h': opt->show_help = 1; break;
    case 'V': opt->show_version = 1; break;
    case OPT_LIST_THEMES: opt->list_themes = 1; break;
    case OPT_LIST_BACKENDS: opt->list_backends = 1; break;
    case OPT_XSS_ADD: opt->xscreensaver_add = 1; break;
    case OPT_SAVER: opt->saver = 1; break;
    case OPT_ON_TOP: opt->on_top = 1; break;
    case OPT_FPS: opt->fps = 1; break;
    case OPT_DIAGNOSTICS: opt->diagnostics = 1; break;
    }
    return 0;
}

/* Colormap, monochrome and visual requests: nothing to do for a GL program, whose window's
   own visual is always used. */
static int lava_cli_ignore(struct lava_cli_state *st, const lava_cli_option *o, const char *arg)
{
    if (o->id == OPT_VISUAL && !arg[0])
        return lava_fail(st->err, st->n, "--visual: expected a visual name or id");
    return 0;
}

/* Where the lamp is drawn: the one mode, last given wins. */
static int lava_cli_mode(struct lava_cli_state *st, const lava_cli_option *o, const char *arg)
{
    lava_options *opt = st->opt;
    switch (o->id) {
    case OPT_WINDOW: opt->mode = LAVA_MODE_WINDOW; break;
    case OPT_FULLSCREEN: opt->mode = LAVA_MODE_FULLSCREEN; break;
    case OPT_HEADLESS: opt->mode = LAVA_MODE_HEADLESS; break;
    case OPT_WIDGET: opt->mode = LAVA_MODE_WIDGET; break;
    case OPT_ROOT:
        opt->mode = LAVA_MODE_FOREIGN;
        opt->root = 1;
        break;
    case OPT_WINDOW_ID:
        if (lava_cli_window_id(arg, &opt->window_id) != 0)
            return lava_fail(st->err, st->n, "--window-id %s: expected an X window id, hex "
                             "(0x1a00003) or decimal", arg);
        opt->mode = LAVA_MODE_FOREIGN;
        break;
    }
    st->mode_given = 1;
    return 0;
}

/* -B -D -G -P -T: a --set of a surface key or of the parameter playing a role. */
static int lava_cli_shorthand(struct lava_cli_state *st, const lava_cli_option *o,
                              const char *arg)
{
    for (size_t i = 0; i < sizeof lava_cli_shorthands / sizeof lava_cli_shorthands[0]; i++) {
        if (lava_cli_shorthands[i].letter != o->letter)
            continue;
        const char *key = lava_cli_shorthands[i].key;
        char origin[80];
        snprintf(origin, sizeof origin, "-%c%s", o->letter, arg);
        return key ? lava_cli_add_setting(st->opt, key, strlen(key), arg, origin, st->err, st->n)
                   : lava_cli_add_role_setting(st->opt, lava_cli_shorthands[i].role, arg, origin,
                                               st->err, st->n);
    }
    return 0;
}

/* --backend NAME: a file name in the plugin directories, so no path. */
static int lava_cli_backend_name(struct lava_cli_state *st, const char *arg)
{
    for (const char *p = arg; *p; p++)
        if (!(isalnum((unsigned char)*p) || *p == '_' || *p == '-'))
            return lava_fail(st->err, st->n, "--backend %s: a backend name has only letters, "
                             "digits, '_' and '-' (see --list-backends)", arg);
    if (!arg[0] || strlen(arg) > 63)
        return lava_fail(st->err, st->n, "--backend: expected a name of 1 to 63 characters");
    st->opt->backend = arg;
    return 0;
}

/* --seed N: any 64-bit whole number. */
static int lava_cli_seed(struct lava_cli_state *st, const char *arg)
{
    char *end = NULL;
    unsigned long long v = 0;
    errno = 0;
    if (isdigit((unsigned char)arg[0]))
        v = strtoull(arg, &end, 10);
    if (!end || *end || errno == ERANGE)
        return lava_fail(st->err, st->n, "--seed %s: expected a whole number from 0 to %llu",
                         arg, (unsigned long long)UINT64_MAX);
    st->opt->seed = v;
    st->opt->seed_given = 1;
    return 0;
}

/* What lamp: theme, backend and their parameters, seed, speed, quality. */
static int lava_cli_lamp(struct lava_cli_state *st, const lava_cli_option *o, const char *arg)
{
    lava_options *opt = st->opt;
    char *err = st->err;
    size_t n = st->n;
    long l;
    double d;
    switch (o->id) {
    case OPT_THEME:
        if (!arg[0])
            return lava_fail(err, n, "--theme: expected a theme name or a path");
        opt->theme = arg;
        break;
    case OPT_BACKEND:
        return lava_cli_backend_name(st, arg);
    case OPT_BACKEND_DIR: {
        if (!realpath(arg, opt->backend_dir_buf))
            return lava_fail(err, n, "--backend-dir %s: %s", arg, strerror(errno));
        struct stat where;
        if (stat(opt->backend_dir_buf, &where) != 0 || !S_ISDIR(where.st_mode))
            return lava_fail(err, n, "--backend-dir %s: not a directory", arg);
        opt->backend_dir = opt->backend_dir_buf;
        break;
    }
    case OPT_SET: {
        const char *eq = strchr(arg, '=');
        char origin[80];
        snprintf(origin, sizeof origin, "--set %s", arg);
        if (!eq)
            return lava_fail(err, n, "%s: expected KEY=VALUE", origin);
        return lava_cli_add_setting(opt, arg, (size_t)(eq - arg), eq + 1, origin, err, n);
    }
    case OPT_SEED:
        return lava_cli_seed(st, arg);
    case OPT_COUNT:
        if (lava_cli_parse_long(arg, &l) != 0 || l < 1 || l > 1000000)
            return lava_fail(err, n, "--count %s: expected a whole number from 1 to 1000000",
                             arg);
        opt->count = l;
        break;
    case OPT_AMOUNT:
        if (lava_cli_parse_double(arg, &d) != 0 || d < 0.1 || d > 10.0)
            return lava_fail(err, n, "--amount %s: expected a number from 0.1 to 10", arg);
        opt->amount = d;
        break;
    case OPT_START:
        if (strcmp(arg, "cold") == 0)
            opt->start = LAVA_START_COLD;
        else if (strcmp(arg, "warm") == 0)
            opt->start = LAVA_START_WARM;
        else
            return lava_fail(err, n, "--start %s: expected cold or warm", arg);
        break;
    case OPT_TIME_SCALE:
        if (lava_cli_parse_double(arg, &d) != 0 || d < 0.01 || d > 1000.0)
            return lava_fail(err, n, "--time-scale %s: expected a number from 0.01 to 1000",
                             arg);
        opt->time_scale = d;
        break;
    case OPT_QUALITY:
        for (int i = 0; i < LAVA_QUALITY_COUNT; i++)
            if (strcmp(arg, lava_cli_quality_names[i]) == 0) {
                opt->quality = (lava_quality)i;
                return 0;
            }
        return lava_fail(err, n, "--quality %s: expected low, medium, high or ultra", arg);
    }
    return 0;
}

/* How it is shown: window geometry, frame rate, X display. */
static int lava_cli_display(struct lava_cli_state *st, const lava_cli_option *o,
                            const char *arg)
{
    lava_options *opt = st->opt;
    char *err = st->err;
    size_t n = st->n;
    long l;
    double d;
    const char *rest;
    switch (o->id) {
    case OPT_GEOMETRY:
        if (lava_cli_parse_size(arg, &opt->width, &opt->height, &rest) != 0)
            return lava_fail(err, n, "--geometry %s: expected WxH[+X+Y], W and H from 16 to "
                             "16384", arg);
        if (*rest) {
            if (lava_cli_parse_position(rest, &opt->x, &opt->y) != 0)
                return lava_fail(err, n, "--geometry %s: expected WxH[+X+Y], e.g. "
                                 "600x900+40+40", arg);
            opt->has_position = 1;
        }
        break;
    case OPT_DELAY:
        if (lava_cli_parse_long(arg, &l) != 0 || l < 0 || l > 10000000)
            return lava_fail(err, n, "--delay %s: expected microseconds between frames, 0 to "
                             "10000000", arg);
        opt->delay_us = l;
        /* The frame-rate cap it means; 0 (as fast as possible) is the cap's maximum. */
        opt->rate = l == 0 ? LAVA_RATE_AS_FAST_AS_POSSIBLE
                           : fmin(LAVA_RATE_AS_FAST_AS_POSSIBLE, fmax(1.0, 1e6 / (double)l));
        opt->rate_given = 1;
        break;
    case OPT_RATE:
        if (lava_cli_parse_double(arg, &d) != 0 || d < 1.0 || d > LAVA_RATE_AS_FAST_AS_POSSIBLE)
            return lava_fail(err, n, "--rate %s: expected frames per second from 1 to 1000",
                             arg);
        opt->rate = d;
        opt->rate_given = 1;
        break;
    case OPT_LOOK:
        return parse_look(arg, opt, err, n);
    case OPT_DISPLAY:
        if (!arg[0])
            return lava_fail(err, n, "--display: expected an X display name such as :0");
        opt->display = arg;
        break;
    case OPT_MONITOR:
        if (lava_cli_parse_long(arg, &l) != 0 || l < 0 || l > 15)
            return lava_fail(err, n, "--monitor %s: expected a monitor number from 0 to 15",
                             arg);
        opt->monitor = (int)l;
        break;
    }
    return 0;
}

/* What a headless run writes: frames, image size and names, statistics. */
static int lava_cli_headless(struct lava_cli_state *st, const lava_cli_option *o,
                             const char *arg)
{
    lava_options *opt = st->opt;
    char *err = st->err;
    size_t n = st->n;
    long l;
    const char *rest;
    switch (o->id) {
    case OPT_SIZE:
        if (lava_cli_parse_size(arg, &opt->width, &opt->height, &rest) != 0 || *rest)
            return lava_fail(err, n, "--size %s: expected WxH, W and H from 16 to 16384", arg);
        break;
    case OPT_FRAMES:
        if (lava_cli_parse_long(arg, &l) != 0 || l < 1 || l > 100000000)
            return lava_fail(err, n, "--frames %s: expected a whole number from 1 to "
                             "100000000", arg);
        opt->frames = l;
        break;
    case OPT_OUTPUT: {
        if (!lava_cli_ends_with_png(arg))
            return lava_fail(err, n, "--output %s: the file name must end in .png", arg);
        int conversions = lava_cli_output_conversions(arg);
        if (conversions < 0 || conversions > 1)
            return lava_fail(err, n, "--output %s: at most one %%d (or %%0Nd, N up to 20) may "
                             "appear, and a literal %% is written %%%%", arg);
        opt->output = arg;
        break;
    }
    case OPT_STATS:
        if (!arg[0])
            return lava_fail(err, n, "--stats: expected a file name");
        opt->stats = arg;
        break;
    case OPT_SAMPLES:
        if (lava_cli_parse_long(arg, &l) != 0 || l < 1 || l > LAVA_TRACE_MAX_SAMPLES)
            return lava_fail(err, n, "--samples %s: expected samples a pixel from 1 to %d", arg,
                             LAVA_TRACE_MAX_SAMPLES);
        opt->samples = (int)l;
        break;
    case OPT_THREADS:
        if (lava_cli_parse_long(arg, &l) != 0 || l < 0 || l > 256)
            return lava_fail(err, n, "--threads %s: expected a thread count from 0 (every "
                             "processor) to 256", arg);
        opt->threads = (int)l;
        break;
    }
    return 0;
}

/* ---- The option table ------------------------------------------------------------------- */

#define LAVA_CLI_STR_(x) #x
#define LAVA_CLI_STR(x) LAVA_CLI_STR_(x)     /* a number macro as a string, for the help */
#define LAVA_CLI_SIZE(w, h) LAVA_CLI_STR(w) "x" LAVA_CLI_STR(h)
#define LAMP LAVA_CLI_SECTION_LAMP
#define DISPLAY LAVA_CLI_SECTION_DISPLAY
#define XSS LAVA_CLI_XSS_FORM

/* Every option, in the order of the help: long form, letter, value, section, flags, id,
   handler, help. */
static const lava_cli_option lava_cli_options[] = {
    {"--theme", 0, "NAME|PATH", LAMP, 0, OPT_THEME, lava_cli_lamp,
     "lamp theme (default \"" LAVA_DEFAULT_THEME "\"); a PATH contains '/' or ends in .cfg;\n"
     "random: any theme found, chosen by the seed"},
    {"--list-themes", 0, NULL, LAMP, 0, OPT_LIST_THEMES, lava_cli_flag,
     "list themes: name, description, file"},
    {"--backend", 0, "NAME", LAMP, 0, OPT_BACKEND, lava_cli_lamp,
     "simulation backend (default: the theme's)"},
    {"--list-backends", 0, NULL, LAMP, 0, OPT_LIST_BACKENDS, lava_cli_flag,
     "list backends with their parameters, ranges and defaults"},
    {"--backend-dir", 0, "DIR", LAMP, 0, OPT_BACKEND_DIR, lava_cli_lamp,
     "search DIR for backends first"},
    {"--set", 0, "KEY=VALUE", LAMP, 0, OPT_SET, lava_cli_lamp,
     "set a backend or surface parameter (repeatable)"},
    {NULL, 'B', "N", LAMP, 0, 'B', lava_cli_shorthand,
     "set the backend's bond strength (particles: --set bond_strength=N)"},
    {NULL, 'D', "N", LAMP, 0, 'D', lava_cli_shorthand,
     "set the backend's split distance (particles: --set split_distance=N)"},
    {NULL, 'G', "N", LAMP, 0, 'G', lava_cli_shorthand,
     "set the surface grid cell (--set grid_cell=N)"},
    {NULL, 'P', "N", LAMP, 0, 'P', lava_cli_shorthand,
     "set the backend's amount of wax, unclamped (particles: --set particles=N)"},
    {NULL, 'T', "N", LAMP, 0, 'T', lava_cli_shorthand,
     "set the surface iso threshold (--set iso_threshold=N)"},
    {"--count", 0, "N", LAMP, 0, OPT_COUNT, lava_cli_lamp,
     "pieces of wax, whatever the backend calls them (particles:\n"
     "particles, box2d: bodies, mesh: blobs), clamped to its range"},
    {"--amount", 0, "X", LAMP, 0, OPT_AMOUNT, lava_cli_lamp,
     "wax relative to the quality level's own amount, 0.1..10 (0.5 half, 2\n"
     "twice), for any backend; clamped to its range"},
    {"--seed", 0, "N", LAMP, 0, OPT_SEED, lava_cli_lamp,
     "random seed; the same seed gives the same lamp (default: 1 headless, a fresh one on "
     "screen, which --fps and --diagnostics print)"},
    {"--start", 0, "cold|warm", LAMP, 0, OPT_START, lava_cli_lamp,
     "cold: the wax pooled and still, as a lamp just switched on; warm: already\n"
     "flowing (the physics run ahead until the first wax rises, at most a\n"
     "second's work). Default warm on a display, cold headless"},
    {"--time-scale", 0, "X", LAMP, 0, OPT_TIME_SCALE, lava_cli_lamp,
     "simulated seconds per real second, 0.01..1000 (default 1)"},
    {"--quality", 0, "LEVEL", LAMP, 0, OPT_QUALITY, lava_cli_lamp,
     "low, medium, high or ultra: the backend's preset of particle count,\n"
     "substeps, surface grid...; theme and --set override it (default:\n"
     "each backend's own, the benchmark's pick; --list-backends shows it)"},

    {"--window", 0, NULL, DISPLAY, XSS, OPT_WINDOW, lava_cli_mode, "in a window (default)"},
    {"--fullscreen", 0, NULL, DISPLAY, 0, OPT_FULLSCREEN, lava_cli_mode, "fullscreen"},
    {"--saver", 0, NULL, DISPLAY, 0, OPT_SAVER, lava_cli_flag,
     "screensaver behaviour: no pointer, any key, button or pointer\n"
     "motion quits (alone it means --fullscreen --saver)"},
    {"--widget", 0, NULL, DISPLAY, 0, OPT_WIDGET, lava_cli_mode,
     "desk widget: small borderless window (default "
     LAVA_CLI_SIZE(LAVA_WIDGET_WIDTH, LAVA_WIDGET_HEIGHT) "), drag to\n"
     "move; position, size, theme and backend kept in widget.cfg"},
    {"--on-top", 0, NULL, DISPLAY, 0, OPT_ON_TOP, lava_cli_flag,
     "widget: stay above other windows"},
    {"--root", 0, NULL, DISPLAY, XSS, OPT_ROOT, lava_cli_mode,
     "draw into $XSCREENSAVER_WINDOW (xscreensaver), else the root window"},
    {"--window-id", 0, "ID", DISPLAY, XSS, OPT_WINDOW_ID, lava_cli_mode,
     "draw into the X window ID (hex 0x... or decimal)"},
    {"--geometry", 0, "WxH[+X+Y]", DISPLAY, XSS, OPT_GEOMETRY, lava_cli_display,
     "window size and position (default "
     LAVA_CLI_SIZE(LAVA_DEFAULT_WIDTH, LAVA_DEFAULT_HEIGHT) ", or less to fit the screen)"},
    {"--headless", 0, NULL, DISPLAY, 0, OPT_HEADLESS, lava_cli_mode,
     "render without a display into PNG files"},
    {"--frames", 0, "N", DISPLAY, 0, OPT_FRAMES, lava_cli_headless,
     "stop after N frames (headless default 1)"},
    {"--size", 0, "WxH", DISPLAY, 0, OPT_SIZE, lava_cli_headless,
     "headless image size (default " LAVA_CLI_SIZE(LAVA_DEFAULT_WIDTH, LAVA_DEFAULT_HEIGHT)
     ")"},
    {"--output", 0, "FILE.png", DISPLAY, 0, OPT_OUTPUT, lava_cli_headless,
     "headless image (default " LAVA_DEFAULT_OUTPUT "); a %d in the name\n"
     "writes a numbered sequence, one file per frame"},
    {"--rate", 0, "HZ", DISPLAY, 0, OPT_RATE, lava_cli_display,
     "headless: frames per simulated second (default 30); on a display:\n"
     "the frame-rate cap (default 30)"},
    {"--delay", 0, "USEC", DISPLAY, XSS, OPT_DELAY, lava_cli_display,
     "on a display: microseconds between frames (xscreensaver's\n"
     "option; 0 = as fast as possible); the same as --rate 1000000/USEC"},
    {"--look", 0, "LOOK", DISPLAY, 0, OPT_LOOK, lava_cli_display,
     "how the lamp's light is drawn: plain (a fixed light), lit (the bulb's\n"
     "light through the wax, the table and the room lit as much as the wax\n"
     "lets through, the bottle a lens) or full (and the liquid in the wax's\n"
     "shadow, bloom); default full on a GPU, lit on a software rasterizer.\n"
     "-lens, -room, -liquid, -bloom after it leave those out (full-bloom).\n"
     "raytrace (headless only): every pixel's light traced through the glass,\n"
     "the liquid and the wax, seconds to minutes a frame: the reference"},
    {"--samples", 0, "N", DISPLAY, 0, OPT_SAMPLES, lava_cli_headless,
     "--look raytrace: light paths a pixel, 1.." LAVA_CLI_STR(LAVA_TRACE_MAX_SAMPLES)
     " (default " LAVA_CLI_STR(LAVA_TRACE_DEFAULT_SAMPLES) "); the noise halves with\n"
     "four times as many"},
    {"--threads", 0, "N", DISPLAY, 0, OPT_THREADS, lava_cli_headless,
     "--look raytrace: threads (default 0: one a processor)"},
    {"--fps", 0, NULL, DISPLAY, XSS, OPT_FPS, lava_cli_flag,
     "print frame statistics and the render stages' times on exit (ray traced:\n"
     "each frame's time); show a counter on a display"},
    {"--diagnostics", 0, NULL, DISPLAY, 0, OPT_DIAGNOSTICS, lava_cli_flag,
     "start in the diagnostic view"},
    {"--stats", 0, "FILE", DISPLAY, 0, OPT_STATS, lava_cli_headless,
     "write one CSV line per simulated second (blobs, splits, merges...); - is standard "
     "output"},
    {"--monitor", 0, "N", DISPLAY, 0, OPT_MONITOR, lava_cli_display,
     "fullscreen, saver and --root: only monitor N (0 the primary, then left\n"
     "to right); without it every monitor shows a lamp of its own"},
    {"--display", 0, "NAME", DISPLAY, XSS, OPT_DISPLAY, lava_cli_display,
     "the X display to use (default $DISPLAY)"},
    {"--xscreensaver-add", 0, NULL, DISPLAY, 0, OPT_XSS_ADD, lava_cli_flag,
     "put the lamp first in your xscreensaver list (~/.xscreensaver), so that\n"
     "xscreensaver-settings offers it; the rest of the file is kept as it is"},
    {"--install", 0, NULL, DISPLAY, XSS, OPT_INSTALL, lava_cli_ignore,
     "xscreensaver's colormap request: accepted and ignored"},
    {"--mono", 0, NULL, DISPLAY, XSS, OPT_MONO, lava_cli_ignore,
     "xscreensaver's monochrome request: accepted and ignored"},
    {"--visual", 0, "V", DISPLAY, XSS, OPT_VISUAL, lava_cli_ignore,
     "xscreensaver's visual request: accepted and ignored (the window's\n"
     "own visual is used)"},
    {"--help", 'h', NULL, DISPLAY, 0, 'h', lava_cli_flag, "this help"},
    {"--version", 'V', NULL, DISPLAY, 0, 'V', lava_cli_flag, "version and ABI"},
};

#undef LAMP
#undef DISPLAY
#undef XSS

#define LAVA_CLI_OPTION_COUNT (sizeof lava_cli_options / sizeof lava_cli_options[0])

const lava_cli_option *lava_cli_option_table(size_t *count)
{
    if (count)
        *count = LAVA_CLI_OPTION_COUNT;
    return lava_cli_options;
}

const lava_cli_option *lava_cli_option_named(const char *word)
{
    if (!word || word[0] != '-' || !word[1])
        return NULL;
    for (size_t i = 0; i < LAVA_CLI_OPTION_COUNT; i++) {
        const lava_cli_option *o = &lava_cli_options[i];
        int xss = o->long_name && (o->flags & LAVA_CLI_XSS_FORM);
        if ((o->long_name && strcmp(word, o->long_name) == 0) ||
            (o->letter && word[1] == o->letter && !word[2]) ||
            (xss && strcmp(word, o->long_name + 1) == 0))
            return o;
    }
    return NULL;
}

/* Copies argv with the xscreensaver single-dash forms (LAVA_CLI_XSS_FORM: the words every
   hack is given by the daemon, its settings GUI or a user copying their command lines)
   rewritten to ours before getopt_long sees them. Exact words only, so the -B -D -G -P -T
   shorthands keep their meaning, and the values of options are left alone. NULL when out of
   memory. */
static char **lava_cli_rewrite_xss_forms(int argc, char **argv)
{
    char **args = calloc((size_t)argc + 1, sizeof *args);
    if (!args)
        return NULL;
    int skip = 0;
    for (int i = 0; i < argc; i++) {
        args[i] = argv[i];
        if (i == 0 || !argv[i])
            continue;
        if (skip) {
            skip = 0;
            continue;
        }
        if (strcmp(argv[i], "--") == 0) {
            for (i++; i < argc; i++)
                args[i] = argv[i];
            break;
        }
        const lava_cli_option *o = lava_cli_option_named(argv[i]);
        if (o && argv[i][1] != '-' && argv[i][2])     /* "-root", not "-h" */
            args[i] = (char *)o->long_name;
        skip = o && o->metavar;       /* "--theme -root", "-P 9": the value follows */
    }
    return args;
}

/* The getopt_long tables made from lava_cli_options: the long forms, and the letters with a
   ':' after those that take a value (a leading ':' reports a missing value as ':'). */
static void lava_cli_getopt_tables(struct option *longs, char *shorts)
{
    size_t k = 0;
    *shorts++ = ':';
    for (size_t i = 0; i < LAVA_CLI_OPTION_COUNT; i++) {
        const lava_cli_option *o = &lava_cli_options[i];
        int has_arg = o->metavar ? required_argument : no_argument;
        if (o->long_name)
            longs[k++] = (struct option){o->long_name + 2, has_arg, NULL, o->id};
        if (o->letter) {
            *shorts++ = o->letter;
            if (o->metavar)
                *shorts++ = ':';
        }
    }
    longs[k] = (struct option){NULL, 0, NULL, 0};
    *shorts = '\0';
}

static const lava_cli_option *lava_cli_option_by_id(int id)
{
    for (size_t i = 0; i < LAVA_CLI_OPTION_COUNT; i++)
        if (lava_cli_options[i].id == id)
            return &lava_cli_options[i];
    return NULL;
}

static int lava_cli_parse_options(int argc, char **argv, struct lava_cli_state *st)
{
    struct option longs[LAVA_CLI_OPTION_COUNT + 1];
    char shorts[2 * LAVA_CLI_OPTION_COUNT + 2];
    lava_cli_getopt_tables(longs, shorts);
    char *err = st->err;
    size_t n = st->n;
    opterr = 0;
    optind = 0; /* glibc: 0 also resets its internal state, so parsing can be repeated */
    int c;
    while ((c = getopt_long(argc, argv, shorts, longs, NULL)) != -1) {
        const lava_cli_option *o = c == ':' || c == '?' ? NULL : lava_cli_option_by_id(c);
        if (o) {
            if (o->handle(st, o, optarg) != 0)
                return -1;
            continue;
        }
        const char *what = c == ':' ? "expects a value" : "unknown option";
        if (optopt > 0 && optopt < 256)
            return lava_fail(err, n, "-%c: %s", optopt, what);
        return lava_fail(err, n, "%s: %s", argv[optind - 1], what);
    }
    if (optind < argc && optind > 1 && strcmp(argv[optind - 1], "--") == 0)
        return lava_fail(err, n, "%s: unexpected argument after '--' (lavalamp takes options "
                         "only, no file names)", argv[optind]);
    if (optind < argc)
        return lava_fail(err, n, "%s: unexpected argument (options start with --)",
                         argv[optind]);
    if (st->opt->count && st->opt->amount)
        return lava_fail(err, n, "--count and --amount both set the amount of wax: give one");
    /* "--saver" alone is the fullscreen saver; with --window it is a window that quits on
       input, which is how it is tried out. */
    if (st->opt->saver && !st->mode_given)
        st->opt->mode = LAVA_MODE_FULLSCREEN;
    if (st->opt->raytrace && st->opt->mode != LAVA_MODE_HEADLESS)
        return lava_fail(err, n, "--look raytrace: headless only (add --headless): a frame "
                         "takes seconds to minutes");
    if ((st->opt->samples || st->opt->threads) && !st->opt->raytrace)
        return lava_fail(err, n, "--%s: only with --look raytrace",
                         st->opt->samples ? "samples" : "threads");
    return 0;
}

int lava_cli_parse(int argc, char **argv, lava_options *opt, char *err, size_t n)
{
    memset(opt, 0, sizeof *opt);
    opt->mode = LAVA_MODE_WINDOW;
    opt->time_scale = 1.0;
    opt->rate = 30.0;
    opt->seed = 1;
    opt->delay_us = -1;
    opt->quality = LAVA_QUALITY_BACKEND_DEFAULT;
    opt->look = LAVA_CLI_LOOK_AUTO;
    opt->start = LAVA_START_DEFAULT;
    opt->monitor = -1;
    if (argc < 1 || !argv)
        return 0;
    char **args = lava_cli_rewrite_xss_forms(argc, argv);
    if (!args)
        return lava_fail(err, n, "out of memory");
    struct lava_cli_state st = {opt, 0, err, n};
    int rc = lava_cli_parse_options(argc, args, &st);
    free(args);
    return rc;
}
