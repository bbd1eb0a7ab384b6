/* Command-line parsing with getopt_long. Values are checked here (ranges, formats); backend
   parameters are only collected, since their ranges are known once the backend is loaded. */
#include "cli.h"

#include <ctype.h>
#include <errno.h>
#include <getopt.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

enum {
    OPT_THEME = 256, OPT_LIST_THEMES, OPT_BACKEND, OPT_LIST_BACKENDS, OPT_BACKEND_DIR, OPT_SET,
    OPT_SEED, OPT_WINDOW, OPT_FULLSCREEN, OPT_GEOMETRY, OPT_HEADLESS, OPT_FRAMES, OPT_SIZE,
    OPT_OUTPUT, OPT_FPS, OPT_TIME_SCALE, OPT_DIAGNOSTICS, OPT_RATE, OPT_STATS,
    OPT_ROOT, OPT_WINDOW_ID, OPT_SAVER, OPT_WIDGET, OPT_ON_TOP, OPT_DELAY, OPT_INSTALL,
    OPT_VISUAL, OPT_MONO, OPT_QUALITY, OPT_DISPLAY, OPT_COUNT
};

static const struct option long_options[] = {
    {"help", no_argument, NULL, 'h'},
    {"version", no_argument, NULL, 'V'},
    {"theme", required_argument, NULL, OPT_THEME},
    {"list-themes", no_argument, NULL, OPT_LIST_THEMES},
    {"backend", required_argument, NULL, OPT_BACKEND},
    {"list-backends", no_argument, NULL, OPT_LIST_BACKENDS},
    {"backend-dir", required_argument, NULL, OPT_BACKEND_DIR},
    {"set", required_argument, NULL, OPT_SET},
    {"seed", required_argument, NULL, OPT_SEED},
    {"window", no_argument, NULL, OPT_WINDOW},
    {"fullscreen", no_argument, NULL, OPT_FULLSCREEN},
    {"geometry", required_argument, NULL, OPT_GEOMETRY},
    {"headless", no_argument, NULL, OPT_HEADLESS},
    {"frames", required_argument, NULL, OPT_FRAMES},
    {"size", required_argument, NULL, OPT_SIZE},
    {"output", required_argument, NULL, OPT_OUTPUT},
    {"fps", no_argument, NULL, OPT_FPS},
    {"time-scale", required_argument, NULL, OPT_TIME_SCALE},
    {"diagnostics", no_argument, NULL, OPT_DIAGNOSTICS},
    {"rate", required_argument, NULL, OPT_RATE},
    {"stats", required_argument, NULL, OPT_STATS},
    {"root", no_argument, NULL, OPT_ROOT},
    {"window-id", required_argument, NULL, OPT_WINDOW_ID},
    {"saver", no_argument, NULL, OPT_SAVER},
    {"widget", no_argument, NULL, OPT_WIDGET},
    {"on-top", no_argument, NULL, OPT_ON_TOP},
    {"delay", required_argument, NULL, OPT_DELAY},
    {"install", no_argument, NULL, OPT_INSTALL},
    {"visual", required_argument, NULL, OPT_VISUAL},
    {"mono", no_argument, NULL, OPT_MONO},
    {"quality", required_argument, NULL, OPT_QUALITY},
    {"display", required_argument, NULL, OPT_DISPLAY},
    {"count", required_argument, NULL, OPT_COUNT},
    {NULL, 0, NULL, 0}
};

/* The single-dash long options every xscreensaver hack is given (by the daemon, its settings
   GUI or a user copying their command lines), rewritten to ours before getopt_long sees them.
   An exact-token list, so the -B -D -G -P -T shorthands keep their meaning. */
static const struct { const char *single, *dashed; } xss_forms[] = {
    {"-root", "--root"}, {"-window", "--window"}, {"-window-id", "--window-id"},
    {"-fps", "--fps"}, {"-delay", "--delay"}, {"-install", "--install"},
    {"-visual", "--visual"}, {"-mono", "--mono"}, {"-display", "--display"},
    {"-geometry", "--geometry"},
};

static const char *const quality_names[LAVA_QUALITY_COUNT] = { "low", "medium", "high", "ultra" };

/* The seed report's single-letter flags, kept as shorthands for --set: the surface's own
   keys, or the backend parameter playing a role (key NULL). */
static const struct { char letter; const char *key; lava_param_role role; } shorthands[] = {
    {'B', NULL, LAVA_ROLE_BOND_STRENGTH}, {'D', NULL, LAVA_ROLE_SPLIT_DISTANCE},
    {'G', "grid_cell", 0}, {'P', NULL, LAVA_ROLE_AMOUNT}, {'T', "iso_threshold", 0},
};

static int fail(char *err, size_t n, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, n, fmt, ap);
    va_end(ap);
    return -1;
}

static int parse_double(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno == ERANGE || !isfinite(v))
        return -1;
    *out = v;
    return 0;
}

static int parse_long(const char *s, long *out)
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
static int parse_size(const char *s, int *w, int *h, const char **rest)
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
static int parse_position(const char *s, int *x, int *y)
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

const char *lava_cli_quality_name(lava_quality q)
{
    return (unsigned)q < LAVA_QUALITY_COUNT ? quality_names[q] : "default";
}

/* Does this long option take a value (so the next argument is not an option)? */
static int takes_value(const char *arg)
{
    const char *name = arg + 2;
    size_t n = strcspn(name, "=");
    if (name[n] == '=')
        return 0;
    for (const struct option *o = long_options; o->name; o++)
        if (strlen(o->name) == n && strncmp(o->name, name, n) == 0)
            return o->has_arg == required_argument;
    return 0;
}

/* Copies argv with the xscreensaver single-dash forms rewritten; values of options are
   left alone. NULL when out of memory. */
static char **rewrite_xss_forms(int argc, char **argv)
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
        const char *a = argv[i];
        if (strcmp(a, "--") == 0) {
            for (i++; i < argc; i++)
                args[i] = argv[i];
            break;
        }
        for (size_t k = 0; k < sizeof xss_forms / sizeof xss_forms[0]; k++)
            if (strcmp(a, xss_forms[k].single) == 0) {
                args[i] = (char *)xss_forms[k].dashed;
                break;
            }
        if (args[i][0] == '-' && args[i][1] == '-')
            skip = takes_value(args[i]);
        else if (a[0] == '-' && a[1] && strchr("BDGPT", a[1]) && a[2] == '\0')
            skip = 1;     /* "-P 9": the value follows */
    }
    return args;
}

static int add_setting(lava_options *opt, const char *key, size_t key_len, const char *value,
                       const char *origin, char *err, size_t n)
{
    if (opt->set_count >= LAVA_CLI_MAX_SETS)
        return fail(err, n, "%s: too many parameter settings (at most %d)", origin,
                    LAVA_CLI_MAX_SETS);
    lava_setting *s = &opt->sets[opt->set_count];
    if (key_len == 0 || key_len >= sizeof s->key)
        return fail(err, n, "%s: expected KEY=VALUE with a key of 1 to %zu characters",
                    origin, sizeof s->key - 1);
    for (size_t i = 0; i < key_len; i++)
        if (!(islower((unsigned char)key[i]) || isdigit((unsigned char)key[i]) || key[i] == '_'))
            return fail(err, n, "%s: a parameter key has only a-z, 0-9 and _", origin);
    if (value[0] == '\0' || strlen(value) >= sizeof s->value)
        return fail(err, n, "%s: expected a value of 1 to %zu characters", origin,
                    sizeof s->value - 1);
    double unused;
    if (parse_double(value, &unused) != 0)
        return fail(err, n, "%s: '%s' is not a number", origin, value);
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
static int add_role_setting(lava_options *opt, lava_param_role role, const char *value,
                            const char *origin, char *err, size_t n)
{
    /* Any valid key passes add_setting's checks; the key is then cleared for the role. */
    if (add_setting(opt, "role", 4, value, origin, err, n) != 0)
        return -1;
    lava_setting *s = &opt->sets[opt->set_count - 1];
    s->key[0] = '\0';
    s->by_role = 1;
    s->role = role;
    return 0;
}

/* Widest %0Nd: a long has at most 20 characters, so wider only pads with zeros. */
#define OUTPUT_WIDTH_MAX 20

/* Reads the N of a %0Nd at *p (which points past the '%'), saturating so that a long run of
   digits cannot overflow; returns a value above OUTPUT_WIDTH_MAX for any too-wide field. */
static int output_width(const char **p)
{
    int width = 0;
    if (**p == '0')
        while (isdigit((unsigned char)**p)) {
            if (width <= OUTPUT_WIDTH_MAX)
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
        if (output_width(&p) > OUTPUT_WIDTH_MAX || *p != 'd')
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
            int width = output_width(&p);
            if (*p != 'd' || width > OUTPUT_WIDTH_MAX)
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

static int ends_with_png(const char *s)
{
    size_t n = strlen(s);
    return n > 4 && strcasecmp(s + n - 4, ".png") == 0;
}

static int parse_options(int argc, char **argv, lava_options *opt, char *err, size_t n);

int lava_cli_parse(int argc, char **argv, lava_options *opt, char *err, size_t n)
{
    memset(opt, 0, sizeof *opt);
    opt->mode = LAVA_MODE_WINDOW;
    opt->time_scale = 1.0;
    opt->rate = 30.0;
    opt->seed = 1;
    opt->delay_us = -1;
    opt->quality = LAVA_QUALITY_BACKEND_DEFAULT;
    if (argc < 1 || !argv)
        return 0;
    char **args = rewrite_xss_forms(argc, argv);
    if (!args)
        return fail(err, n, "out of memory");
    int rc = parse_options(argc, args, opt, err, n);
    free(args);
    return rc;
}

static int parse_options(int argc, char **argv, lava_options *opt, char *err, size_t n)
{
    int mode_given = 0;
    opterr = 0;
    optind = 0; /* glibc: 0 also resets its internal state, so parsing can be repeated */
    int c;
    while ((c = getopt_long(argc, argv, ":hVB:D:G:P:T:", long_options, NULL)) != -1) {
        const char *arg = optarg;
        long l;
        double d;
        const char *rest;
        switch (c) {
        case 'h': opt->show_help = 1; break;
        case 'V': opt->show_version = 1; break;
        case OPT_THEME:
            if (!arg[0])
                return fail(err, n, "--theme: expected a theme name or a path");
            opt->theme = arg;
            break;
        case OPT_LIST_THEMES: opt->list_themes = 1; break;
        case OPT_BACKEND:
            for (const char *p = arg; *p; p++)
                if (!(isalnum((unsigned char)*p) || *p == '_' || *p == '-'))
                    return fail(err, n, "--backend %s: a backend name has only letters, digits, "
                                "'_' and '-' (see --list-backends)", arg);
            if (!arg[0] || strlen(arg) > 63)
                return fail(err, n, "--backend: expected a name of 1 to 63 characters");
            opt->backend = arg;
            break;
        case OPT_LIST_BACKENDS: opt->list_backends = 1; break;
        case OPT_BACKEND_DIR:
            if (!realpath(arg, opt->backend_dir_buf))
                return fail(err, n, "--backend-dir %s: %s", arg, strerror(errno));
            opt->backend_dir = opt->backend_dir_buf;
            break;
        case OPT_SET: {
            const char *eq = strchr(arg, '=');
            char origin[80];
            snprintf(origin, sizeof origin, "--set %s", arg);
            if (!eq)
                return fail(err, n, "%s: expected KEY=VALUE", origin);
            if (add_setting(opt, arg, (size_t)(eq - arg), eq + 1, origin, err, n) != 0)
                return -1;
            break;
        }
        case 'B': case 'D': case 'G': case 'P': case 'T':
            for (size_t i = 0; i < sizeof shorthands / sizeof shorthands[0]; i++) {
                if (shorthands[i].letter != c)
                    continue;
                char origin[80];
                snprintf(origin, sizeof origin, "-%c%s", c, arg);
                if (shorthands[i].key ? add_setting(opt, shorthands[i].key,
                                                    strlen(shorthands[i].key), arg, origin,
                                                    err, n)
                                      : add_role_setting(opt, shorthands[i].role, arg, origin,
                                                         err, n))
                    return -1;
            }
            break;
        case OPT_SEED: {
            char *end;
            errno = 0;
            if (!isdigit((unsigned char)arg[0]))
                return fail(err, n, "--seed %s: expected a whole number from 0 to %llu", arg,
                            (unsigned long long)UINT64_MAX);
            unsigned long long v = strtoull(arg, &end, 10);
            if (*end || errno == ERANGE)
                return fail(err, n, "--seed %s: expected a whole number from 0 to %llu", arg,
                            (unsigned long long)UINT64_MAX);
            opt->seed = v;
            break;
        }
        case OPT_WINDOW: opt->mode = LAVA_MODE_WINDOW; mode_given = 1; break;
        case OPT_FULLSCREEN: opt->mode = LAVA_MODE_FULLSCREEN; mode_given = 1; break;
        case OPT_HEADLESS: opt->mode = LAVA_MODE_HEADLESS; mode_given = 1; break;
        case OPT_WIDGET: opt->mode = LAVA_MODE_WIDGET; mode_given = 1; break;
        case OPT_ROOT:
            opt->mode = LAVA_MODE_FOREIGN;
            opt->root = 1;
            mode_given = 1;
            break;
        case OPT_WINDOW_ID:
            if (lava_cli_window_id(arg, &opt->window_id) != 0)
                return fail(err, n, "--window-id %s: expected an X window id, hex (0x1a00003) "
                            "or decimal", arg);
            opt->mode = LAVA_MODE_FOREIGN;
            mode_given = 1;
            break;
        case OPT_SAVER: opt->saver = 1; break;
        case OPT_ON_TOP: opt->on_top = 1; break;
        case OPT_DELAY:
            if (parse_long(arg, &l) != 0 || l < 0 || l > 10000000)
                return fail(err, n, "--delay %s: expected microseconds between frames, 0 to "
                            "10000000", arg);
            opt->delay_us = l;
            /* The frame-rate cap it means; 0 (as fast as possible) is the cap's maximum. */
            opt->rate = l == 0 ? LAVA_RATE_AS_FAST_AS_POSSIBLE
                               : fmin(LAVA_RATE_AS_FAST_AS_POSSIBLE, fmax(1.0, 1e6 / (double)l));
            opt->rate_given = 1;
            break;
        case OPT_INSTALL: case OPT_MONO:
            break;    /* colormap and monochrome requests: nothing to do for a GL program */
        case OPT_VISUAL:
            if (!arg[0])
                return fail(err, n, "--visual: expected a visual name or id");
            break;    /* the window's own visual is always used */
        case OPT_QUALITY: {
            int found = -1;
            for (int i = 0; i < LAVA_QUALITY_COUNT; i++)
                if (strcmp(arg, quality_names[i]) == 0)
                    found = i;
            if (found < 0)
                return fail(err, n, "--quality %s: expected low, medium, high or ultra", arg);
            opt->quality = (lava_quality)found;
            break;
        }
        case OPT_COUNT:
            if (parse_long(arg, &l) != 0 || l < 1 || l > 1000000)
                return fail(err, n, "--count %s: expected a whole number from 1 to 1000000", arg);
            opt->count = l;
            break;
        case OPT_DISPLAY:
            if (!arg[0])
                return fail(err, n, "--display: expected an X display name such as :0");
            opt->display = arg;
            break;
        case OPT_GEOMETRY:
            if (parse_size(arg, &opt->width, &opt->height, &rest) != 0)
                return fail(err, n, "--geometry %s: expected WxH[+X+Y], W and H from 16 to "
                            "16384", arg);
            if (*rest) {
                if (parse_position(rest, &opt->x, &opt->y) != 0)
                    return fail(err, n, "--geometry %s: expected WxH[+X+Y], e.g. 600x900+40+40",
                                arg);
                opt->has_position = 1;
            }
            break;
        case OPT_SIZE:
            if (parse_size(arg, &opt->width, &opt->height, &rest) != 0 || *rest)
                return fail(err, n, "--size %s: expected WxH, W and H from 16 to 16384", arg);
            break;
        case OPT_FRAMES:
            if (parse_long(arg, &l) != 0 || l < 1 || l > 100000000)
                return fail(err, n, "--frames %s: expected a whole number from 1 to 100000000",
                            arg);
            opt->frames = l;
            break;
        case OPT_OUTPUT: {
            if (!ends_with_png(arg))
                return fail(err, n, "--output %s: the file name must end in .png", arg);
            int conversions = lava_cli_output_conversions(arg);
            if (conversions < 0 || conversions > 1)
                return fail(err, n, "--output %s: at most one %%d (or %%0Nd, N up to 20) may "
                            "appear, and a literal %% is written %%%%", arg);
            opt->output = arg;
            break;
        }
        case OPT_STATS:
            if (!arg[0])
                return fail(err, n, "--stats: expected a file name");
            opt->stats = arg;
            break;
        case OPT_FPS: opt->fps = 1; break;
        case OPT_TIME_SCALE:
            if (parse_double(arg, &d) != 0 || d < 0.01 || d > 1000.0)
                return fail(err, n, "--time-scale %s: expected a number from 0.01 to 1000", arg);
            opt->time_scale = d;
            break;
        case OPT_DIAGNOSTICS: opt->diagnostics = 1; break;
        case OPT_RATE:
            if (parse_double(arg, &d) != 0 || d < 1.0 || d > LAVA_RATE_AS_FAST_AS_POSSIBLE)
                return fail(err, n, "--rate %s: expected frames per second from 1 to 1000", arg);
            opt->rate = d;
            opt->rate_given = 1;
            break;
        case ':':
            if (optopt > 0 && optopt < 256)
                return fail(err, n, "-%c: expects a value", optopt);
            return fail(err, n, "%s: expects a value", argv[optind - 1]);
        default:
            if (optopt > 0 && optopt < 256)
                return fail(err, n, "-%c: unknown option", optopt);
            return fail(err, n, "%s: unknown option", argv[optind - 1]);
        }
    }
    if (optind < argc)
        return fail(err, n, "%s: unexpected argument (options start with --)", argv[optind]);
    /* "--saver" alone is the fullscreen saver; with --window it is a window that quits on
       input, which is how it is tried out. */
    if (opt->saver && !mode_given)
        opt->mode = LAVA_MODE_FULLSCREEN;
    return 0;
}

void lava_cli_usage(FILE *out, const char *program)
{
    fprintf(out, "usage: %s [--theme NAME|PATH] [--backend NAME] [--set KEY=VALUE]... "
            "[--window|--fullscreen|--widget|--root|--window-id ID|--headless] [options]   "
            "(--help for all)\n", program);
}

void lava_cli_help(FILE *out, const char *program)
{
    lava_cli_usage(out, program);
    fprintf(out,
"\n"
"A real-time 3D lava lamp: wax heated by the bulb rises, splits, collides, cools and sinks.\n"
"\n"
"Lamp:\n"
"  --theme NAME|PATH    lamp theme (default \"" LAVA_DEFAULT_THEME "\"); a PATH contains '/' or ends in .cfg\n"
"  --list-themes        list themes: name, description, file\n"
"  --backend NAME       simulation backend (default: the theme's)\n"
"  --list-backends      list backends with their parameters, ranges and defaults\n"
"  --backend-dir DIR    search DIR for backends first\n"
"  --set KEY=VALUE      set a backend or surface parameter (repeatable)\n"
"  -B N -D N -G N -P N -T N\n"
"                       the seed report's flags: bond_strength, split_distance, grid_cell,\n"
"                       particles, iso_threshold (same as --set KEY=N)\n"
"  --count N            pieces of wax, whatever the backend calls them (particles:\n"
"                       particles, box2d: bodies, mesh: blobs), clamped to its range\n"
"  --seed N             random seed; the same seed gives the same lamp (default 1)\n"
"  --time-scale X       simulated seconds per real second, 0.01..1000 (default 1)\n"
"  --quality LEVEL      low, medium, high or ultra: the backend's preset of particle count,\n"
"                       substeps, surface grid...; theme and --set override it (default:\n"
"                       each backend's own, the benchmark's pick; --list-backends shows it)\n"
"\n"
"Display:\n"
"  --window             in a window (default)\n"
"  --fullscreen         fullscreen\n"
"  --saver              screensaver behaviour: no pointer, any key, button or pointer\n"
"                       motion quits (alone it means --fullscreen --saver)\n"
"  --widget             desk widget: small borderless window (default %dx%d), drag to\n"
"                       move; position, size, theme and backend kept in widget.cfg\n"
"  --on-top             widget: stay above other windows\n"
"  --root               draw into $XSCREENSAVER_WINDOW (xscreensaver), else the root window\n"
"  --window-id ID       draw into the X window ID (hex 0x... or decimal)\n"
"  --geometry WxH[+X+Y] window size and position (default %dx%d)\n"
"  --headless           render without a display into PNG files\n"
"  --frames N           stop after N frames (headless default 1)\n"
"  --size WxH           headless image size (default %dx%d)\n"
"  --output FILE.png    headless image (default " LAVA_DEFAULT_OUTPUT "); a %%d in the name\n"
"                       writes a numbered sequence, one file per frame\n"
"  --rate HZ            headless: frames per simulated second (default 30); on a display:\n"
"                       the frame-rate cap (default 30)\n"
"  --delay USEC         on a display: microseconds between frames (xscreensaver's\n"
"                       option; 0 = as fast as possible); the same as --rate 1000000/USEC\n"
"  --fps                print frame statistics on exit; show a counter on a display\n"
"  --diagnostics        start in the diagnostic view\n"
"  --stats FILE         write one CSV line per simulated second (blobs, splits, merges...)\n"
"  --display NAME       the X display to use (default $DISPLAY)\n"
"  --install --mono --visual V\n"
"                       accepted for xscreensaver and ignored (the window's visual is used)\n"
"  -root -window -window-id -fps -delay -install -visual -mono -display -geometry\n"
"                       single-dash forms, as xscreensaver writes them\n"
"  -h, --help           this help\n"
"  -V, --version        version and ABI\n"
"\n"
"Keys (window, fullscreen, widget):\n"
"  left-drag, arrows    rotate around the lamp (widget: left-drag moves the window)\n"
"  right-drag, wheel    zoom (widget: a right click, or M, opens its menu: next theme,\n"
"                       next backend, always on top, quit)\n"
"  P pause   R diagnostics   F fullscreen   T next theme   B next backend   Q or Esc quit\n"
"  O (widget) always on top or not\n"
"  A / Z raise / lower the iso threshold   S / X grow / shrink the surface grid cells\n"
"  G show the surface grid (the cells the wax surface passes through)\n"
"  With --saver any key, button or pointer motion quits; --root and --window-id read no\n"
"  input at all (xscreensaver handles it).\n"
"\n"
"Files and environment:\n"
"  $XDG_CONFIG_HOME/lavalamp/themes/*.cfg   your themes (default ~/.config/lavalamp/themes)\n"
"  $XDG_CONFIG_HOME/lavalamp/widget.cfg     the widget's position, size, theme, backend\n"
"  $XDG_DATA_DIRS/lavalamp/themes/*.cfg     system themes\n"
"  $LAVALAMP_BACKEND_PATH                   colon-separated extra backend directories\n"
"  $XSCREENSAVER_WINDOW                     the window --root draws into (set by xscreensaver)\n"
"\n"
"Exit status: 0 success (also when the window drawn into goes away), 1 failure, 2 bad\n"
"command line or unusable backend.\n",
            LAVA_WIDGET_WIDTH, LAVA_WIDGET_HEIGHT,
            LAVA_DEFAULT_WIDTH, LAVA_DEFAULT_HEIGHT, LAVA_DEFAULT_WIDTH, LAVA_DEFAULT_HEIGHT);
}
