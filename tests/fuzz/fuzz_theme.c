/* Fuzz target for the theme loader and validator: any bytes in, either a theme inside every
   documented limit or one "NAME:LINE: ..." error out, and never a file opened. */
#define _GNU_SOURCE /* RTLD_NEXT */
#include "fuzz.h"
#include "theme.h"

#include <ctype.h>
#include <dlfcn.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FUZZ_THEME_NAME "fuzz.cfg"
#define EPS 1e-9

static int forbid_reads;    /* set while the loader runs */
static int reads_refused;
static char refused_path[256];
static int broken;

/* Interposes the C library's fopen for the whole program: libconfig's @include opens its
   file with it, so a read-mode open while the loader runs is a theme reaching outside its
   file. It is refused (and reported afterwards); writes pass, since libFuzzer writes its
   crash artifacts with fopen from inside the crash handler. */
FILE *fopen(const char *path, const char *mode)
{
    static FILE *(*real_fopen)(const char *, const char *);
    if (forbid_reads && mode && mode[0] == 'r') {
        reads_refused++;
        snprintf(refused_path, sizeof refused_path, "%s", path ? path : "(null)");
        return NULL;
    }
    if (!real_fopen) {
        void *sym = dlsym(RTLD_NEXT, "fopen");
        memcpy(&real_fopen, &sym, sizeof real_fopen);
    }
    return real_fopen ? real_fopen(path, mode) : NULL;
}

static void fault(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void fault(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("fuzz_theme: invariant broken: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    broken = 1;
}

#define EXPECT(cond, ...) do { if (!(cond)) fault(__VA_ARGS__); } while (0)

static int within(double v, double lo, double hi)
{
    return isfinite(v) && v >= lo - EPS && v <= hi + EPS;
}

static int terminated(const char *s, size_t size)
{
    return memchr(s, '\0', size) != NULL;
}

static int tame_name(const char *s, size_t size)
{
    if (!terminated(s, size) || !s[0])
        return 0;
    for (const char *p = s; *p; p++)
        if (!isalnum((unsigned char)*p) && *p != '_' && *p != '-')
            return 0;
    return 1;
}

static void on_warning(void *user, const char *message)
{
    int *count = user;
    (*count)++;
    EXPECT(message && strncmp(message, FUZZ_THEME_NAME ":", sizeof FUZZ_THEME_NAME) == 0,
           "warning not of the form \"FILE:LINE: ...\": %.200s", message ? message : "(null)");
}

static void check_rgb(const char *what, lava_rgb c)
{
    EXPECT(within(c.r, 0, 1) && within(c.g, 0, 1) && within(c.b, 0, 1),
           "colour %s out of [0, 1]: %g %g %g", what, c.r, c.g, c.b);
}

static void check_sections(const char *what, const lava_section *s, int count)
{
    EXPECT(count >= 0 && count <= LAVA_THEME_MAX_SECTIONS, "%s_count %d", what, count);
    if (count < 0 || count > LAVA_THEME_MAX_SECTIONS)
        return;
    for (int i = 0; i < count; i++) {
        EXPECT(s[i].shape >= LAVA_SECTION_CYLINDER && s[i].shape <= LAVA_SECTION_CURVE,
               "%s[%d] shape %d", what, i, (int)s[i].shape);
        EXPECT(within(s[i].height, 0.05, 100.0), "%s[%d] height %g", what, i, s[i].height);
        EXPECT(within(s[i].bottom, 0.0, 150.0) && within(s[i].top, 0.0, 150.0),
               "%s[%d] radii %g %g", what, i, s[i].bottom, s[i].top);
        EXPECT(s[i].degree >= 0 && s[i].degree <= LAVA_BOTTLE_MAX_DEGREE, "%s[%d] degree %d",
               what, i, s[i].degree);
        for (int k = 0; k <= 16; k++) {
            double r = lava_section_radius(&s[i], k / 16.0);
            /* The validator samples densely; allow what it cannot see between samples. */
            EXPECT(within(r, -1e-6, 150.0 + 1e-6), "%s[%d] radius %g at s = %g", what, i, r,
                   k / 16.0);
        }
    }
}

static void check_theme(const lava_theme *t)
{
    EXPECT(terminated(t->name, sizeof t->name) && t->name[0], "empty or unterminated name");
    EXPECT(terminated(t->description, sizeof t->description), "unterminated description");
    EXPECT(strcmp(t->path, FUZZ_THEME_NAME) == 0, "path \"%.100s\"", t->path);

    const lava_bottle *b = &t->bottle;
    EXPECT(within(b->height, 5.0, 200.0), "bottle height %g", b->height);
    EXPECT(b->degree >= 0 && b->degree <= LAVA_BOTTLE_MAX_DEGREE, "bottle degree %d",
           b->degree);
    for (int i = 0; i <= LAVA_BOTTLE_MAX_DEGREE; i++)
        EXPECT(within(b->coeff[i], -10000.0, 10000.0), "bottle coeff[%d] %g", i, b->coeff[i]);
    EXPECT(within(b->min_radius, 0.2, 100.0) && within(b->max_radius, 0.2, 100.0) &&
           b->min_radius <= b->max_radius, "bottle radius range %g..%g", b->min_radius,
           b->max_radius);
    for (int k = 0; k <= 64 && isfinite(b->height); k++) {
        double r = lava_bottle_radius(b, b->height * k / 64.0);
        EXPECT(within(r, 0.2 - 1e-6, 100.0 + 1e-6), "bottle radius %g at y = %g", r,
               b->height * k / 64.0);
    }
    EXPECT(within(t->glass_thickness, 0.05, 3.0), "glass thickness %g", t->glass_thickness);
    check_sections("base", t->base, t->base_count);
    check_sections("cap", t->cap, t->cap_count);

    check_rgb("wax", t->wax);
    check_rgb("wax_hot", t->wax_hot);
    check_rgb("liquid", t->liquid);
    check_rgb("glass", t->glass);
    check_rgb("base", t->base_colour);
    check_rgb("cap", t->cap_colour);
    check_rgb("background", t->background);
    check_rgb("light", t->light);
    EXPECT(within(t->glass_opacity, 0, 1) && within(t->liquid_opacity, 0, 1),
           "opacities %g %g", t->glass_opacity, t->liquid_opacity);
    EXPECT(within(t->liquid_index, 1.0, 2.0) && within(t->wax_light_depth, 0.2, 20.0),
           "optics %g %g", t->liquid_index, t->wax_light_depth);
    double bottom = lava_bottle_radius(&t->bottle, 0.0);
    EXPECT(t->coil.turns == 0.0 ||
           (within(t->coil.turns, 1.0, 24.0) && within(t->coil.wire, 0.02, 1.0) &&
            within(t->coil.radius, t->coil.wire, bottom - 2.0 * t->coil.wire) &&
            within(t->coil.height, 0.0, 0.5 * t->bottle.height)),
           "coil %g turns, radius %g, height %g, wire %g", t->coil.turns, t->coil.radius,
           t->coil.height, t->coil.wire);
    check_rgb("coil", t->coil_colour);
    EXPECT(within(t->wax_fraction, 0.01, 0.5), "wax fraction %g", t->wax_fraction);
    EXPECT(within(t->bulb_power, 5.0, 200.0), "bulb power %g", t->bulb_power);

    EXPECT(tame_name(t->backend, sizeof t->backend), "backend \"%.80s\"", t->backend);
    EXPECT(t->group_count >= 0 && t->group_count <= LAVA_THEME_MAX_GROUPS, "group_count %d",
           t->group_count);
    for (int i = 0; i < t->group_count && i < LAVA_THEME_MAX_GROUPS; i++) {
        const lava_theme_group *g = &t->groups[i];
        EXPECT(tame_name(g->backend, sizeof g->backend), "group %d name", i);
        EXPECT(lava_theme_group_for(t, g->backend) != NULL, "group %s not found", g->backend);
        EXPECT(g->param_count >= 0 && g->param_count <= LAVA_THEME_MAX_GROUP_PARAMS,
               "group %d param_count %d", i, g->param_count);
        for (int j = 0; j < g->param_count && j < LAVA_THEME_MAX_GROUP_PARAMS; j++)
            EXPECT(terminated(g->params[j].key, sizeof g->params[j].key) &&
                   g->params[j].key[0] && isfinite(g->params[j].value) && g->params[j].line > 0,
                   "group %d param %d", i, j);
    }

    /* What the rest of the program derives from a theme must be finite too. */
    lava_lamp lamp;
    lava_theme_lamp(t, &lamp);
    EXPECT(isfinite(lamp.wax_volume) && lamp.wax_volume > 0.0, "wax volume %g",
           lamp.wax_volume);
    double v = lava_bottle_volume(&t->bottle);
    EXPECT(isfinite(v) && v > 0.0, "bottle volume %g", v);
    double hb = lava_theme_base_height(t), hc = lava_theme_cap_height(t);
    EXPECT(within(hb, 0.0, 1600.0) && within(hc, 0.0, 1600.0), "base/cap height %g %g", hb, hc);
}

int lava_fuzz_theme(const uint8_t *data, size_t size)
{
    static lava_theme theme, untouched;
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    if (size)
        memcpy(text, data, size);
    text[size] = '\0';   /* a NUL inside ends the text, as for any C string */

    broken = 0;
    reads_refused = 0;
    memset(&theme, 0x5a, sizeof theme);
    memcpy(&untouched, &theme, sizeof theme);
    char err[512];
    int warnings = 0;
    forbid_reads = 1;
    int rc = lava_theme_load_string(text, FUZZ_THEME_NAME, &theme, err, sizeof err,
                                    on_warning, &warnings);
    forbid_reads = 0;
    EXPECT(reads_refused == 0, "the loader tried to open \"%s\"", refused_path);
    EXPECT(rc == 0 || rc == -1, "returned %d", rc);
    if (rc == 0) {
        check_theme(&theme);
    } else {
        EXPECT(terminated(err, sizeof err), "unterminated error");
        EXPECT(strncmp(err, FUZZ_THEME_NAME ":", sizeof FUZZ_THEME_NAME) == 0 && err[9],
               "error not of the form \"FILE:LINE: ...\": %.200s", err);
        EXPECT(memcmp(&theme, &untouched, sizeof theme) == 0,
               "a failed load changed the caller's theme");
        /* A short buffer gets the same message cut short, still terminated. */
        char small[12];
        forbid_reads = 1;
        int rc2 = lava_theme_load_string(text, FUZZ_THEME_NAME, &theme, small, sizeof small,
                                         NULL, NULL);
        forbid_reads = 0;
        EXPECT(rc2 == -1, "second load returned %d", rc2);
        EXPECT(terminated(small, sizeof small) && strncmp(small, err, strlen(small)) == 0,
               "short error buffer: \"%.12s\" vs \"%.100s\"", small, err);
    }
    free(text);
    return broken;
}

#ifdef LAVA_LIBFUZZER
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* libFuzzer's entry: a broken invariant is a crash, so the input is kept as an artifact. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (lava_fuzz_theme(data, size) != 0)
        abort();
    return 0;
}
#endif
