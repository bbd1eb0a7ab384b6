/* Tests for the theme loader: shipped themes load; every class of error names the right line;
   polynomials, volumes, lamp filling; finding and listing themes along the search path. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "paths.h"
#include "theme.h"

#ifndef LAVA_SOURCE_DIR
#error "LAVA_SOURCE_DIR must be defined (the Makefile's PATH_DEFS)"
#endif

#define THEMES_DIR LAVA_SOURCE_DIR "/themes"
#define FIXTURES_DIR LAVA_SOURCE_DIR "/tests/data/themes"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* cmocka 1.1.5 has no double comparison: |a - b| <= eps, showing both values if not. */
#define assert_near(a, b, eps)                                                               \
    do {                                                                                     \
        double a_ = (a), b_ = (b);                                                           \
        if (!(fabs(a_ - b_) <= (double)(eps)))                                               \
            fail_msg("%s = %.17g, expected %.17g (within %g)", #a, a_, b_, (double)(eps));   \
    } while (0)

/* The temporary XDG_CONFIG_HOME, set in main() before any lookup happens. */
static char xdg_home[256];

/* ---- Helpers ----------------------------------------------------------------------------- */

typedef struct warnings {
    int count;
    char text[16][512];
} warnings;

static void collect_warning(void *user, const char *message)
{
    warnings *w = user;
    if (w->count < 16)
        snprintf(w->text[w->count], sizeof w->text[0], "%s", message);
    w->count++;
}

/* Loads text, expecting success with no warnings. */
static void load_ok(const char *text, lava_theme *t)
{
    char err[512] = "";
    warnings w = { 0 };
    int rc = lava_theme_load_string(text, "test.cfg", t, err, sizeof err, collect_warning, &w);
    if (rc != 0)
        fail_msg("expected to load, got: %s", err);
    assert_int_equal(w.count, 0);
}

/* Loads text, expecting failure with "test.cfg:LINE: " followed by something containing
   `what`. */
static void load_fails(const char *text, int line, const char *what)
{
    char err[512] = "";
    lava_theme t;
    int rc = lava_theme_load_string(text, "test.cfg", &t, err, sizeof err, NULL, NULL);
    assert_int_equal(rc, -1);
    char prefix[64];
    snprintf(prefix, sizeof prefix, "test.cfg:%d: ", line);
    if (strncmp(err, prefix, strlen(prefix)) != 0 || !strstr(err, what))
        fail_msg("expected \"%s...%s\", got \"%s\"", prefix, what, err);
}

/* The text of line `line` (1-based) of a file, for checking that a fixture marks the line
   a test expects. */
static void file_line(const char *path, int line, char *out, size_t size)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    out[0] = '\0';
    char buf[1024];
    for (int i = 1; fgets(buf, sizeof buf, f); i++)
        if (i == line) {
            snprintf(out, size, "%s", buf);
            break;
        }
    fclose(f);
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    assert_true(fputs(text, f) >= 0);
    assert_int_equal(fclose(f), 0);
}

static const char *minimal =
    "name = \"minimal\";\n"
    "bottle = { height = 20.0; radius = [ 4.0 ]; };\n";

/* ---- Shipped themes ---------------------------------------------------------------------- */

static void test_shipped_themes_load(void **state)
{
    (void)state;
    DIR *d = opendir(THEMES_DIR);
    assert_non_null(d);
    int count = 0;
    const char *wanted[] = { "astro", "astro-baby", "jet", "cylinder", "globe", "night-light" };
    int seen[6] = { 0 };
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        size_t n = strlen(de->d_name);
        if (n < 5 || strcmp(de->d_name + n - 4, ".cfg") != 0)
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", THEMES_DIR, de->d_name);
        lava_theme t;
        char err[512] = "";
        warnings w = { 0 };
        if (lava_theme_load(path, &t, err, sizeof err, collect_warning, &w) != 0)
            fail_msg("shipped theme %s: %s", de->d_name, err);
        if (w.count)
            fail_msg("shipped theme %s warns: %s", de->d_name, w.text[0]);
        /* Its name is its file name, so --theme NAME finds what --list-themes shows. */
        assert_int_equal(strncmp(t.name, de->d_name, n - 4), 0);
        assert_int_equal(strlen(t.name), n - 4);
        assert_string_equal(t.backend, "particles");
        assert_true(t.description[0] != '\0');
        assert_string_equal(t.path, path);
        assert_true(t.bottle.min_radius >= 0.2);
        assert_true(t.base_count >= 1 && t.cap_count >= 1);
        double total = t.bottle.height + lava_theme_base_height(&t) + lava_theme_cap_height(&t);
        assert_true(total > 10.0 && total < 80.0);
        for (int i = 0; i < 6; i++)
            if (strcmp(t.name, wanted[i]) == 0)
                seen[i] = 1;
        count++;
    }
    closedir(d);
    assert_true(count >= 6);
    for (int i = 0; i < 6; i++)
        if (!seen[i])
            fail_msg("theme %s is not shipped", wanted[i]);
}

/* The report's lamps have the shapes it describes. */
static void test_shipped_shapes(void **state)
{
    (void)state;
    lava_theme t;
    char err[512];
    assert_int_equal(lava_theme_load(THEMES_DIR "/astro-baby.cfg", &t, err, sizeof err, NULL,
                                     NULL), 0);
    assert_int_equal(t.base_count, 2);
    assert_int_equal(t.base[0].shape, LAVA_SECTION_CONE);
    assert_int_equal(t.base[1].shape, LAVA_SECTION_CONE);
    assert_int_equal(t.cap_count, 2);
    assert_int_equal(t.cap[0].shape, LAVA_SECTION_CONE);
    assert_int_equal(t.cap[1].shape, LAVA_SECTION_DISC);

    assert_int_equal(lava_theme_load(THEMES_DIR "/astro.cfg", &t, err, sizeof err, NULL, NULL),
                     0);
    /* Wider in the lower part than at the top; glass about 28 cm, overall about 43 cm. */
    double r_low = lava_bottle_radius(&t.bottle, 0.25 * t.bottle.height);
    double r_top = lava_bottle_radius(&t.bottle, t.bottle.height);
    assert_true(r_low > r_top + 1.5);
    assert_true(t.bottle.max_radius >= 4.0 && t.bottle.max_radius <= 6.5);
    double total = t.bottle.height + lava_theme_base_height(&t) + lava_theme_cap_height(&t);
    assert_true(fabs(total - 43.0) < 3.0);

    assert_int_equal(lava_theme_load(THEMES_DIR "/globe.cfg", &t, err, sizeof err, NULL, NULL),
                     0);
    double mid = lava_bottle_radius(&t.bottle, 0.5 * t.bottle.height);
    assert_true(mid > 2.5 * lava_bottle_radius(&t.bottle, 0.0));
    assert_true(mid > 2.5 * lava_bottle_radius(&t.bottle, t.bottle.height));

    assert_int_equal(lava_theme_load(THEMES_DIR "/cylinder.cfg", &t, err, sizeof err, NULL,
                                     NULL), 0);
    assert_near(t.bottle.min_radius, t.bottle.max_radius, 1e-12);
}

/* ---- Errors, each at its line ------------------------------------------------------------ */

typedef struct fixture_case {
    const char *file;
    int line;
    const char *what;
} fixture_case;

static void test_fixture_errors(void **state)
{
    (void)state;
    static const fixture_case cases[] = {
        { "bad-syntax.cfg", 6, "syntax error" },
        { "bad-type.cfg", 9, "colours.wax must be a string \"#rrggbb\"" },
        { "bad-range.cfg", 5, "bottle.height must be between 5 and 200 cm, got 1000" },
        { "bad-radius.cfg", 6, "at y = 11.2 cm" },
        { "bad-missing.cfg", 4, "missing required key 'bottle.height'" },
        { "bad-missing-name.cfg", 1, "missing required key 'name'" },
        { "bad-include.cfg", 4, "@include is not allowed" },
        { "bad-sections.cfg", 21, "too many sections (17, at most 16)" },
        { "bad-long-string.cfg", 3, "name is too long (75 bytes, at most 63)" },
        { "bad-section-radius.cfg", 6, "base[2].top must be between 0 and" },
        { "bad-parameter.cfg", 7, "parameters.particles.bond_strength must be a number" },
        { "bad-big-integer.cfg", 5, "4294967301 is too large" },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char path[4096], err[512] = "", expect[4200];
        snprintf(path, sizeof path, "%s/%s", FIXTURES_DIR, cases[i].file);
        /* The fixture itself marks the line with an arrow: table and file agree. */
        char text[1024];
        file_line(path, cases[i].line, text, sizeof text);
        if (!strstr(text, "<-"))
            fail_msg("%s:%d is not marked \"<-\"", cases[i].file, cases[i].line);
        lava_theme t;
        strcpy(t.name, "untouched");
        int rc = lava_theme_load(path, &t, err, sizeof err, NULL, NULL);
        assert_int_equal(rc, -1);
        snprintf(expect, sizeof expect, "%s:%d: ", path, cases[i].line);
        if (strncmp(err, expect, strlen(expect)) != 0 || !strstr(err, cases[i].what))
            fail_msg("%s: expected \"%s...%s\", got \"%s\"", cases[i].file, expect,
                     cases[i].what, err);
        /* A failed load leaves the caller's theme alone. */
        assert_string_equal(t.name, "untouched");
    }
}

static void test_unknown_keys_warn(void **state)
{
    (void)state;
    lava_theme t;
    char err[512] = "";
    warnings w = { 0 };
    const char *path = FIXTURES_DIR "/warn-unknown.cfg";
    assert_int_equal(lava_theme_load(path, &t, err, sizeof err, collect_warning, &w), 0);
    assert_int_equal(w.count, 4);
    static const struct { int line; const char *text; } expect[] = {
        { 3, "unknown key 'colour' (ignored)" },
        { 7, "unknown key 'foo' in bottle (ignored)" },
        { 11, "unknown key 'flare' in base[1] (ignored)" },
        { 15, "unknown key 'lqiuid' in colours (ignored)" },
    };
    for (int i = 0; i < 4; i++) {
        char want[4200];
        snprintf(want, sizeof want, "%s:%d: %s", path, expect[i].line, expect[i].text);
        assert_string_equal(w.text[i], want);
    }
    /* Integers stood in for floats, and everything known was still read. */
    assert_near(t.bottle.height, 20.0, 0.0);
    assert_int_equal(t.bottle.degree, 2);
    assert_near(t.base[0].top, 4.4, 1e-12);
    assert_near(t.wax.r, 1.0f, 1e-6f);
    assert_near(t.wax.g, 0.0f, 1e-6f);
    /* Parameters are kept as written, with their lines, booleans as 0/1. */
    assert_int_equal(t.group_count, 2);
    const lava_theme_group *g = lava_theme_group_for(&t, "particles");
    assert_non_null(g);
    assert_int_equal(g->param_count, 3);
    assert_string_equal(g->params[0].key, "particles");
    assert_near(g->params[0].value, 1500.0, 0.0);
    assert_string_equal(g->params[1].key, "bond_strength");
    assert_near(g->params[1].value, 2.0, 0.0);
    assert_near(g->params[2].value, 1.0, 0.0);
    assert_int_equal(g->params[0].line, 17);
    assert_int_equal(g->line, 17);
    g = lava_theme_group_for(&t, "box2d");
    assert_non_null(g);
    assert_int_equal(g->param_count, 1);
    assert_near(g->params[0].value, 200.0, 0.0);
    assert_null(lava_theme_group_for(&t, "mesh"));
    assert_null(lava_theme_group_for(NULL, "mesh"));
}

static void test_errors_in_text(void **state)
{
    (void)state;
    /* Wrong types, each named. */
    load_fails("name = 5;\nbottle = { height = 20.0; radius = [4.0]; };\n", 1,
               "name must be a string");
    load_fails("name = \"x\";\nbottle = 5;\n", 2, "bottle must be a group");
    load_fails("name = \"x\";\nbottle = { height = \"tall\"; radius = [4.0]; };\n", 2,
               "bottle.height must be a number (cm), got a string");
    load_fails("name = \"x\";\nbottle = { height = 20.0;\n  radius = \"round\"; };\n", 3,
               "bottle.radius must be a list of polynomial coefficients");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "colours = { wax = \"red\"; };\n", 3, "six hex digits");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "base = { shape = \"cone\"; };\n", 3, "base must be a list of sections");
    /* Ranges, with the range and the value. */
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0];\n"
               "  glass_thickness = 9; };\n", 3,
               "bottle.glass_thickness must be between 0.05 and 3 cm, got 9");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n\n"
               "wax = { amount = 0.9; };\n", 4, "wax.amount must be between 0.01 and 0.5, got 0.9");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "bulb = { power = -3; };\n", 3, "bulb.power must be between 5 and 200 W, got -3");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "room = { temperature = 55; };\n", 3,
               "room.temperature must be between 0 and 40 C, got 55");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "colours = { glass_opacity = 1.5; };\n", 3,
               "colours.glass_opacity must be between 0 and 1, got 1.5");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "optics = { liquid_index = 0.5; };\n", 3,
               "optics.liquid_index must be between 1 and 2, got 0.5");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "optics = { wax_light_depth = 0; };\n", 3,
               "optics.wax_light_depth must be between 0.2 and 20 cm, got 0");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [400.0]; };\n", 2,
               "bottle.radius must stay at most 100 cm");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "coil = { turns = 0.5; };\n", 3, "coil.turns must be between 1 and 24, got 0.5");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "coil = { radius = 3.9; wire = 0.1; };\n", 3,
               "coil.radius must be between 0.1 and 3.8 cm, got 3.9");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "coil = { height = 11; };\n", 3, "coil.height must be between 0 and 10 cm, got 11");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [1.0]; };\n"
               "coil = { wire = 0.5; };\n", 3, "coil.wire 0.5 cm is too thick for the bottle's "
               "bottom radius 1 cm");
    load_fails("name = \"x\";\nbottle = { height = 1e999; radius = [4.0]; };\n", 2,
               "bottle.height must be a finite number");
    load_fails("name = \"\";\nbottle = { height = 20.0; radius = [4.0]; };\n", 1,
               "name must not be empty");
    /* A dip below the minimum between two ends that are fine: r(t) = 4 - 16t + 16t^2 is 0
       at t = 0.5 only. */
    load_fails("name = \"x\";\nbottle = { height = 20.0;\n\n radius = [4.0, -16.0, 16.0]; };\n",
               4, "down to 0 cm at y = 10 cm");
    /* Polynomial sizes. */
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = []; };\n", 2,
               "at least one coefficient");
    load_fails("name = \"x\";\nbottle = { height = 20.0;\n"
               "  radius = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]; };\n", 3,
               "10 coefficients, at most 9");
    /* libconfig refuses mixed arrays; the message says what to do. */
    load_fails("name = \"x\";\nbottle = { height = 20.0;\n  radius = [4, 0.5]; };\n", 3,
               "use a list");
    /* Sections. */
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "cap = ( { shape = \"cube\"; height = 1.0; bottom = 2.0; } );\n", 3,
               "cap[1].shape must be one of \"cone\", \"cylinder\", \"disc\", \"curve\", got "
               "\"cube\"");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "cap = (\n  { shape = \"cone\"; height = 1.0; bottom = 2.0; } );\n", 4,
               "missing required key 'cap[1].top'");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "base = ( { shape = \"cylinder\"; height = 0.0; bottom = 2.0; } );\n", 3,
               "base[1].height must be between 0.05 and 100 cm, got 0");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "base = ( { shape = \"disc\"; height = 1.0; bottom = -2.0; } );\n", 3,
               "base[1].bottom must be between 0 and 150 cm, got -2");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "base = ( { shape = \"curve\"; height = 5.0;\n   radius = [1.0, -3.0]; } );\n", 4,
               "base[1].radius must not be negative over the section");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "base = ( 5 );\n", 3, "base[1] must be a group");
    /* Strings: one character over the field is an error, at the field's size it loads. */
    char text[1024], name[LAVA_NAME_MAX + 1];
    memset(name, 'n', LAVA_NAME_MAX);
    name[LAVA_NAME_MAX] = '\0';
    snprintf(text, sizeof text, "bottle = { height = 20.0; radius = [4.0]; };\nname = \"%s\";\n",
             name);
    load_fails(text, 2, "name is too long (64 bytes, at most 63)");
    name[LAVA_NAME_MAX - 1] = '\0';
    snprintf(text, sizeof text, "bottle = { height = 20.0; radius = [4.0]; };\nname = \"%s\";\n",
             name);
    lava_theme t;
    load_ok(text, &t);
    assert_string_equal(t.name, name);
    char desc[300];
    memset(desc, 'd', 299);
    desc[299] = '\0';
    snprintf(text, sizeof text, "%s\n\ndescription = \"%s\";\n", minimal, desc);
    load_fails(text, 5, "description is too long (299 bytes, at most 255)");
    /* Theme strings reach the terminal: no escape sequences, no control characters. */
    snprintf(text, sizeof text, "%s\n\ndescription = \"red \\x1b[2J gone\";\n", minimal);
    load_fails(text, 5, "description has a control character (byte 0x1b at 5): only "
                        "printable text");
    snprintf(text, sizeof text, "bottle = { height = 20.0; radius = [4.0]; };\n"
                                "name = \"a\\nb\";\n");
    load_fails(text, 2, "name has a control character (byte 0x0a at 2): only printable text");
    snprintf(text, sizeof text, "%sbackend = \"../../tmp/evil\";\n", minimal);
    load_fails(text, 3, "backend must be a backend name");
    snprintf(text, sizeof text, "%sbackend = \"%s\";\n", minimal, name);
    load_ok(text, &t);
    /* Parameters. */
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "parameters = { particles = 5; };\n", 3, "parameters.particles must be a group");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
               "parameters = { particles = {\n a = 1;\n b = [1.0]; }; };\n", 5,
               "parameters.particles.b must be a number, got an array");
    /* Syntax: libconfig's own message, at its line; duplicates too. */
    load_fails("name = \"x\";\n\n\nbottle = { height = 20.0; radius = [4.0] ;; };\n", 4,
               "syntax error");
    load_fails("name = \"x\";\nname = \"y\";\n", 2, "duplicate");
    load_fails("", 1, "missing required key 'name'");
    /* A string right before a syntax error leaks inside libconfig 1.5: the loader's own
       check must catch it first (a SANITIZE=1 run reports the leak otherwise). */
    load_fails("name = \"x\";\ncolours = {\n  wax \"#ff0000\";\n};\n", 3,
               "syntax error: expected '=' after 'wax', got a string");
    load_fails("name = \"x\";\ndescription = \"never\n closed;\n", 2,
               "string opened here is never closed");
    load_fails("name = \"x\";\n/* a comment\n\n", 2, "comment opened here is never closed");
    load_fails("name = \"x\";\nbottle = { height = 20cm; };\n", 2,
               "bad number '20cm' (units are not written in a theme)");
    load_fails("name = \"x\";\nbase = [ { shape = \"cone\"; } ];\n", 2,
               "an array [ ... ] holds only numbers, strings or true/false");
    load_fails("name = \"x\";\n\nbase = ( { }, );\n", 3, "expected a value");
    load_fails("name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n}\n", 3,
               "expected a setting name, got '}'");
    load_fails("name = \"x\";\n\x01\n", 2, "unexpected byte 0x01");
    /* Deep nesting is refused, never a stack overflow. */
    char deep[4096];
    int n = snprintf(deep, sizeof deep, "name = \"x\";\na = ");
    for (int i = 0; i < 1000; i++)
        deep[n++] = '(';
    deep[n] = '\0';
    load_fails(deep, 2, "nested more than 32 levels deep");
    /* A comment on a last line with no newline is fine (libconfig alone refuses it). */
    lava_theme t2;
    snprintf(deep, sizeof deep, "%s# the end", minimal);
    load_ok(deep, &t2);
    /* Everything libconfig allows in valid themes still loads: ':' for '=', ',' or nothing
       as a terminator, joined strings, case-insensitive booleans, signed and bare floats. */
    load_ok("name = \"x\" \"y\"\nbottle : { height = +20, radius = (4, -.5e-1, 0.) },\n"
            "parameters = { particles = { a = TRUE; b = 0x10; c = 3e2; d = 5L; }; };\n", &t2);
    assert_string_equal(t2.name, "xy");
    assert_near(t2.bottle.coeff[1], -0.05, 1e-15);
    const lava_theme_group *g = lava_theme_group_for(&t2, "particles");
    assert_non_null(g);
    assert_int_equal(g->param_count, 4);
    assert_near(g->params[0].value, 1.0, 0.0);
    assert_near(g->params[1].value, 16.0, 0.0);
    assert_near(g->params[2].value, 300.0, 0.0);
    assert_near(g->params[3].value, 5.0, 0.0);
}

static void test_too_many_parameters(void **state)
{
    (void)state;
    char text[4096];
    int n = snprintf(text, sizeof text, "%sparameters = {\n  particles = {\n", minimal);
    for (int i = 0; i <= LAVA_THEME_MAX_GROUP_PARAMS; i++)
        n += snprintf(text + n, sizeof text - (size_t)n, "    p%d = %d;\n", i, i);
    snprintf(text + n, sizeof text - (size_t)n, "  };\n};\n");
    /* minimal is 2 lines, then 2 more: p0 is on line 5, the 33rd (p32) on line 37. */
    load_fails(text, 5 + LAVA_THEME_MAX_GROUP_PARAMS, "too many parameters (33, at most 32)");
}

static void test_include_refused(void **state)
{
    (void)state;
    /* An included file that would make the theme valid: if libconfig ever read it, the
       load would succeed. */
    char dir[] = "/tmp/lava-theme-include-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char inc[512], text[1024];
    snprintf(inc, sizeof inc, "%s/part.cfg", dir);
    write_file(inc, "name = \"from-include\";\n");
    const char *forms[] = { "@include \"%s\"\n", "   @include \"%s\"\n", "\t@include \"%s\"\n" };
    for (int i = 0; i < 3; i++) {
        int n = snprintf(text, sizeof text, "bottle = { height = 20.0; radius = [4.0]; };\n\n");
        snprintf(text + n, sizeof text - (size_t)n, forms[i], inc);
        load_fails(text, 3, "@include is not allowed");
    }
    /* Relative to the working directory, too. */
    char cwd[4096];
    assert_non_null(getcwd(cwd, sizeof cwd));
    assert_int_equal(chdir(dir), 0);
    load_fails("bottle = { height = 20.0; radius = [4.0]; };\n@include \"part.cfg\"\n", 2,
               "@include is not allowed");
    assert_int_equal(chdir(cwd), 0);
    unlink(inc);
    rmdir(dir);
}

static void test_file_errors(void **state)
{
    (void)state;
    char err[512];
    lava_theme t;
    assert_int_equal(lava_theme_load("/nonexistent/lava.cfg", &t, err, sizeof err, NULL, NULL),
                     -1);
    assert_string_equal(err, "/nonexistent/lava.cfg: cannot read: No such file or directory");
    assert_int_equal(lava_theme_load(THEMES_DIR, &t, err, sizeof err, NULL, NULL), -1);
    assert_string_equal(err, THEMES_DIR ": cannot read: Is a directory");
    assert_int_equal(lava_theme_load(NULL, &t, err, sizeof err, NULL, NULL), -1);

    /* A NUL byte would silently cut the file short in libconfig. */
    char path[] = "/tmp/lava-theme-nul-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    static const char bytes[] = "name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
                                "\n\0garbage";
    assert_int_equal(write(fd, bytes, sizeof bytes - 1), (ssize_t)(sizeof bytes - 1));
    close(fd);
    assert_int_equal(lava_theme_load(path, &t, err, sizeof err, NULL, NULL), -1);
    char want[600];
    snprintf(want, sizeof want, "%s:4: contains a NUL byte", path);
    assert_int_equal(strncmp(err, want, strlen(want)), 0);
    unlink(path);

    /* A tiny error buffer truncates, never overflows; none at all is allowed too. */
    char small[8];
    assert_int_equal(lava_theme_load_string("name = 5;", "x.cfg", &t, small, sizeof small,
                                            NULL, NULL), -1);
    assert_string_equal(small, "x.cfg:1");
    assert_int_equal(lava_theme_load_string("name = 5;", "x.cfg", &t, NULL, 0, NULL, NULL), -1);
}

/* Mangled themes (bytes dropped, flipped, tokens inserted) never crash, leak or half-load:
   whatever loads still satisfies the loader's promises. Deterministic: a fixed-seed xorshift.
   Most useful under SANITIZE=1. */
static void test_mangled_themes(void **state)
{
    (void)state;
    static const char *const pieces[] = {
        "{", "}", "(", ")", "[", "]", ";", "=", "\"", "-", "9999999999", "1e308", "\n", "#",
        "/*", "0xffffffff1", "true", ".", "L", "e", "\\", "shape = \"curve\";", "base = ();",
        "radius = [1.0,2.0,3.0,4.0,5.0,6.0,7.0,8.0,9.0,10.0];", "@include \"/etc/hostname\"\n",
    };
    char original[8192], text[16384];
    FILE *f = fopen(THEMES_DIR "/astro.cfg", "r");
    assert_non_null(f);
    size_t len0 = fread(original, 1, sizeof original - 1, f);
    fclose(f);
    original[len0] = '\0';
    uint64_t x = 88172645463325252ull;
    int loaded = 0;
    for (int iter = 0; iter < 4000; iter++) {
        memcpy(text, original, len0 + 1);
        size_t len = len0;
        for (int k = 0; k < 1 + iter % 4; k++) {
            x ^= x << 13; x ^= x >> 7; x ^= x << 17;
            size_t pos = (size_t)(x % (len + 1));
            switch ((x >> 32) % 3) {
            case 0: {
                size_t cut = 1 + (x >> 40) % 8;
                if (pos + cut > len)
                    cut = len - pos;
                memmove(text + pos, text + pos + cut, len - pos - cut + 1);
                len -= cut;
                break;
            }
            case 1: {
                const char *p = pieces[(x >> 40) % (sizeof pieces / sizeof pieces[0])];
                size_t n = strlen(p);
                memmove(text + pos + n, text + pos, len - pos + 1);
                memcpy(text + pos, p, n);
                len += n;
                break;
            }
            default:
                if (pos < len)
                    text[pos] = (char)(1 + (x >> 40) % 255);
            }
        }
        lava_theme t;
        char err[256] = "";
        if (lava_theme_load_string(text, "m.cfg", &t, err, sizeof err, NULL, NULL) == 0) {
            loaded++;
            lava_lamp lamp;
            lava_theme_lamp(&t, &lamp);
            assert_true(t.name[0] != '\0');
            assert_true(t.bottle.min_radius >= 0.2 && t.bottle.max_radius <= 100.0);
            assert_true(lamp.wax_volume > 0.0 && isfinite(lamp.wax_volume));
            assert_true(t.base_count >= 0 && t.base_count <= LAVA_THEME_MAX_SECTIONS);
            assert_true(t.cap_count >= 0 && t.cap_count <= LAVA_THEME_MAX_SECTIONS);
        } else {
            /* Every refusal says where. */
            assert_int_equal(strncmp(err, "m.cfg:", 6), 0);
        }
    }
    /* Some mutations only touch comments: the harness does exercise the success path. */
    assert_true(loaded > 100);
}

/* ---- Defaults ---------------------------------------------------------------------------- */

static void test_defaults(void **state)
{
    (void)state;
    lava_theme t;
    load_ok(minimal, &t);
    assert_string_equal(t.name, "minimal");
    assert_string_equal(t.description, "");
    assert_string_equal(t.path, "test.cfg");
    assert_string_equal(t.backend, "particles");
    assert_near(t.glass_thickness, 0.4, 0.0);
    assert_near(t.wax_fraction, 0.12, 0.0);
    assert_near(t.bulb_power, 40.0, 0.0);
    assert_near(t.room_temperature, 21.0, 0.0);
    assert_near(t.glass_opacity, 0.15, 0.0);
    assert_near(t.liquid_opacity, 0.35, 0.0);
    assert_near(t.liquid_index, 1.37, 0.0);
    assert_near(t.wax_light_depth, 3.0, 0.0);
    assert_near(t.coil.turns, 0.0, 0.0);   /* no coil unless the theme asks */
    assert_int_equal(t.group_count, 0);
    /* A coil asked for with no more than its block: four turns, 0.6 of the bottom radius,
       0.06 of the height, a 1 mm wire. */
    load_ok("name = \"x\";\nbottle = { height = 20; radius = [4.0]; };\ncoil = {};\n", &t);
    assert_near(t.coil.turns, 4.0, 0.0);
    assert_near(t.coil.radius, 2.4, 1e-12);
    assert_near(t.coil.height, 1.2, 1e-12);
    assert_near(t.coil.wire, 0.1, 0.0);
    /* Default base: one cone from 1.6x the glass's outer radius down to it. */
    assert_int_equal(t.base_count, 1);
    assert_int_equal(t.base[0].shape, LAVA_SECTION_CONE);
    assert_near(t.base[0].top, 4.4, 1e-12);
    assert_near(t.base[0].bottom, 1.6 * 4.4, 1e-12);
    assert_near(lava_theme_base_height(&t), 6.0, 1e-12);
    assert_int_equal(t.cap_count, 1);
    assert_near(lava_theme_cap_height(&t), 2.4, 1e-12);
    /* Cap colour follows the base colour; hot wax is lighter than wax. */
    assert_near(t.cap_colour.r, t.base_colour.r, 0.0f);
    assert_true(t.wax_hot.r >= t.wax.r && t.wax_hot.g > t.wax.g);

    /* An empty list means no base at all; a scalar radius is a cylinder. */
    load_ok("name = \"x\";\nbottle = { height = 20; radius = 3; };\nbase = ();\ncap = [];\n",
            &t);
    assert_int_equal(t.base_count, 0);
    assert_int_equal(t.cap_count, 0);
    assert_near(lava_theme_base_height(&t), 0.0, 0.0);
    assert_int_equal(t.bottle.degree, 0);
    assert_near(t.bottle.coeff[0], 3.0, 0.0);

    /* Colours parse exactly. */
    load_ok("name = \"x\";\nbottle = { height = 20; radius = 3; };\n"
            "colours = { wax = \"#ff8000\"; cap = \"#0000FF\"; };\n", &t);
    assert_near(t.wax.r, 1.0f, 1e-6f);
    assert_near(t.wax.g, 128.0f / 255.0f, 1e-6f);
    assert_near(t.wax.b, 0.0f, 1e-6f);
    assert_near(t.cap_colour.b, 1.0f, 1e-6f);

    /* A list may mix integers and floats. */
    load_ok("name = \"x\";\nbottle = { height = 20; radius = (5, 4.0, -6); };\n", &t);
    assert_int_equal(t.bottle.degree, 2);
    assert_near(t.bottle.coeff[2], -6.0, 0.0);
}

static void test_section_warnings(void **state)
{
    (void)state;
    lava_theme t;
    char err[512];
    warnings w = { 0 };
    const char *text = "name = \"x\";\nbottle = { height = 20.0; radius = [4.0]; };\n"
                       "base = ( { shape = \"cylinder\"; height = 1.0; bottom = 5.0;\n"
                       "           top = 3.0; },\n"
                       "         { shape = \"curve\"; height = 2.0; radius = [5.0, -1.0];\n"
                       "           bottom = 9.0; } );\n";
    assert_int_equal(lava_theme_load_string(text, "s.cfg", &t, err, sizeof err,
                                            collect_warning, &w), 0);
    assert_int_equal(w.count, 2);
    assert_non_null(strstr(w.text[0], "s.cfg:4: base[1].top is not used by a cylinder"));
    assert_non_null(strstr(w.text[1], "s.cfg:6: base[2]: a curve takes its radii"));
    assert_near(t.base[0].top, 5.0, 0.0);
    assert_near(t.base[1].bottom, 5.0, 1e-12);
    assert_near(t.base[1].top, 4.0, 1e-12);
}

/* ---- Geometry ---------------------------------------------------------------------------- */

static void test_polynomials(void **state)
{
    (void)state;
    lava_bottle b = { .height = 28.0, .degree = 3, .coeff = { 5.0, 4.0, -10.0, 3.5 } };
    /* t = 0.5: 5 + 2 - 2.5 + 0.4375 */
    assert_near(lava_bottle_radius(&b, 14.0), 4.9375, 1e-12);
    /* t = 0.25: 5 + 1 - 0.625 + 0.0546875 */
    assert_near(lava_bottle_radius(&b, 7.0), 5.4296875, 1e-12);
    /* Clamped to the glass. */
    assert_near(lava_bottle_radius(&b, -3.0), 5.0, 1e-12);
    assert_near(lava_bottle_radius(&b, 100.0), 2.5, 1e-12);

    lava_section cone = { .shape = LAVA_SECTION_CONE, .height = 4.0, .bottom = 8.0, .top = 4.0 };
    assert_near(lava_section_radius(&cone, 0.25), 7.0, 1e-12);
    assert_near(lava_section_radius(&cone, 1.0), 4.0, 1e-12);
    assert_near(lava_section_radius(&cone, 2.0), 4.0, 1e-12);
    assert_near(lava_section_radius(&cone, -1.0), 8.0, 1e-12);
    assert_near(lava_section_radius(&cone, NAN), 8.0, 1e-12);
    lava_section cyl = { .shape = LAVA_SECTION_CYLINDER, .height = 1.0, .bottom = 3.0,
                         .top = 3.0 };
    assert_near(lava_section_radius(&cyl, 0.7), 3.0, 0.0);
    lava_section disc = { .shape = LAVA_SECTION_DISC, .height = 0.3, .bottom = 1.6,
                          .top = 1.6 };
    assert_near(lava_section_radius(&disc, 0.5), 1.6, 0.0);
    lava_section curve = { .shape = LAVA_SECTION_CURVE, .height = 12.0, .degree = 2,
                           .coeff = { 7.5, -7.0, 3.9 } };
    /* s = 0.5: 7.5 - 3.5 + 0.975 */
    assert_near(lava_section_radius(&curve, 0.5), 4.975, 1e-12);
    assert_near(lava_section_radius(&curve, 1.0), 4.4, 1e-12);
    assert_near(lava_section_radius(NULL, 0.5), 0.0, 0.0);

    /* A loaded curve section evaluates the same. */
    lava_theme t;
    load_ok("name = \"x\";\nbottle = { height = 20; radius = 3; };\n"
            "base = ( { shape = \"curve\"; height = 12; radius = [7.5, -7.0, 3.9]; } );\n", &t);
    assert_near(lava_section_radius(&t.base[0], 0.5), 4.975, 1e-12);
    assert_near(t.base[0].bottom, 7.5, 1e-12);
    assert_near(t.base[0].top, 4.4, 1e-12);
}

/* The exact volume of a polynomial bottle: pi h sum_ij c_i c_j / (i + j + 1). */
static double exact_volume(const lava_bottle *b)
{
    double s = 0.0;
    for (int i = 0; i <= b->degree; i++)
        for (int j = 0; j <= b->degree; j++)
            s += b->coeff[i] * b->coeff[j] / (i + j + 1);
    return M_PI * b->height * s;
}

static void test_volume(void **state)
{
    (void)state;
    lava_bottle cyl = { .height = 32.0, .degree = 0, .coeff = { 4.0 } };
    assert_near(lava_bottle_volume(&cyl), M_PI * 16.0 * 32.0, 1e-9);
    lava_bottle frustum = { .height = 10.0, .degree = 1, .coeff = { 2.0, 2.0 } };
    /* pi h (R^2 + R r + r^2) / 3 with r = 2, R = 4 */
    assert_near(lava_bottle_volume(&frustum), M_PI * 10.0 * 28.0 / 3.0, 1e-9);
    lava_bottle astro = { .height = 28.0, .degree = 3, .coeff = { 5.0, 4.0, -10.0, 3.5 } };
    double v = lava_bottle_volume(&astro);
    assert_true(fabs(v - exact_volume(&astro)) < 1e-9 * v);
    lava_bottle globe = { .height = 18.0, .degree = 4, .coeff = { 2.34, 40.2, -89.7, 99.0,
                                                                   -49.5 } };
    v = lava_bottle_volume(&globe);
    assert_true(fabs(v - exact_volume(&globe)) < 1e-9 * v);
    lava_bottle none = { .height = 0.0 };
    assert_near(lava_bottle_volume(&none), 0.0, 0.0);
    assert_near(lava_bottle_volume(NULL), 0.0, 0.0);
    lava_bottle wild = { .height = 10.0, .degree = 99, .coeff = { 1.0 } };
    assert_near(lava_bottle_volume(&wild), M_PI * 10.0, 1e-9);
}

static void test_lamp(void **state)
{
    (void)state;
    lava_theme t;
    char err[512];
    assert_int_equal(lava_theme_load(THEMES_DIR "/astro.cfg", &t, err, sizeof err, NULL, NULL),
                     0);
    lava_lamp lamp;
    memset(&lamp, 0x5a, sizeof lamp);
    lava_theme_lamp(&t, &lamp);
    assert_int_equal(lamp.struct_size, sizeof(lava_lamp));
    assert_near(lamp.bottle.height, t.bottle.height, 0.0);
    assert_int_equal(lamp.bottle.degree, t.bottle.degree);
    assert_near(lamp.wax_fraction, t.wax_fraction, 0.0);
    assert_near(lamp.bulb_power, t.bulb_power, 0.0);
    assert_near(lamp.room_temperature, t.room_temperature, 0.0);
    assert_near(lamp.wax_volume, t.wax_fraction * lava_bottle_volume(&t.bottle), 1e-9);
    /* r = 5 + 4t - 10t^2 + 3.5t^3: smallest at the top (2.5), largest where
       4 - 20t + 10.5t^2 = 0. */
    double tm = (20.0 - sqrt(400.0 - 168.0)) / 21.0;
    double rmax = 5.0 + 4.0 * tm - 10.0 * tm * tm + 3.5 * tm * tm * tm;
    assert_near(lamp.bottle.min_radius, 2.5, 1e-12);
    assert_near(lamp.bottle.max_radius, rmax, 1e-9);

    /* Extremes are recomputed, not trusted. */
    t.bottle.min_radius = t.bottle.max_radius = -1.0;
    lava_theme_lamp(&t, &lamp);
    assert_near(lamp.bottle.max_radius, rmax, 1e-9);
    lava_theme_lamp(NULL, &lamp);
    assert_int_equal(lamp.struct_size, sizeof(lava_lamp));
    assert_near(lamp.wax_volume, 0.0, 0.0);
    lava_theme_lamp(&t, NULL);
}

/* ---- Finding and listing ----------------------------------------------------------------- */

static char user_themes[512];

static void count_astro(void *user, const char *path)
{
    int *n = user;
    const char *slash = strrchr(path, '/');
    if (slash && strcmp(slash + 1, "astro.cfg") == 0) {
        n[0]++;
        if (strncmp(path, user_themes, strlen(user_themes)) == 0)
            n[1]++;
    }
    n[2]++;
}

typedef struct name_list {
    int count;
    char names[64][LAVA_NAME_MAX];
} name_list;

static void collect_name(void *user, const char *path)
{
    name_list *l = user;
    const char *slash = strrchr(path, '/');
    if (l->count < 64)
        snprintf(l->names[l->count], LAVA_NAME_MAX, "%s", slash ? slash + 1 : path);
    l->count++;
}

static void test_find_and_list(void **state)
{
    (void)state;
    char path[4096], err[4096];
    /* The user's astro.cfg overrides the shipped one. */
    assert_int_equal(lava_theme_find("astro", path, sizeof path, err, sizeof err), 0);
    char want[1024];
    snprintf(want, sizeof want, "%s/astro.cfg", user_themes);
    assert_string_equal(path, want);
    lava_theme t;
    assert_int_equal(lava_theme_load(path, &t, err, sizeof err, NULL, NULL), 0);
    assert_string_equal(t.description, "my own astro");

    /* Others still come from the shipped themes (the source tree, as we run from the
       build). */
    assert_int_equal(lava_theme_find("jet", path, sizeof path, err, sizeof err), 0);
    size_t n = strlen(path);
    assert_true(n > 8 && strcmp(path + n - 8, "/jet.cfg") == 0);
    assert_int_equal(lava_theme_load(path, &t, err, sizeof err, NULL, NULL), 0);
    assert_string_equal(t.name, "jet");

    /* A name with '/' or ending in .cfg is a path, used as given. */
    assert_int_equal(lava_theme_find(THEMES_DIR "/globe.cfg", path, sizeof path, err,
                                     sizeof err), 0);
    assert_string_equal(path, THEMES_DIR "/globe.cfg");
    assert_int_equal(lava_theme_find("no-such-theme.cfg", path, sizeof path, err, sizeof err),
                     -1);
    assert_string_equal(err, "no-such-theme.cfg: cannot read: No such file or directory");

    /* Not found: the message names the theme and every directory searched. */
    assert_int_equal(lava_theme_find("no-such-theme", path, sizeof path, err, sizeof err), -1);
    assert_non_null(strstr(err, "theme 'no-such-theme' not found"));
    lava_path_list dirs;
    lava_paths_themes(&dirs);
    assert_true(dirs.count >= 2);
    for (int i = 0; i < dirs.count; i++)
        if (!strstr(err, dirs.dirs[i]))
            fail_msg("'%s' does not name %s", err, dirs.dirs[i]);
    assert_non_null(strstr(err, user_themes));
    assert_non_null(strstr(err, THEMES_DIR));
    assert_int_equal(lava_theme_find("", path, sizeof path, err, sizeof err), -1);
    /* A small path buffer is an error, not an overflow. */
    char tiny[8];
    assert_int_equal(lava_theme_find("astro", tiny, sizeof tiny, err, sizeof err), -1);

    /* The list: astro once, from the user's directory; names sorted; every shipped theme. */
    int counts[3] = { 0 };
    int found = lava_theme_list(count_astro, counts);
    assert_int_equal(counts[0], 1);
    assert_int_equal(counts[1], 1);
    assert_int_equal(found, counts[2]);
    name_list names = { 0 };
    assert_int_equal(lava_theme_list(collect_name, &names), found);
    for (int i = 1; i < names.count && i < 64; i++) {
        /* compare without ".cfg": "astro" sorts before "astro-baby" */
        char a[LAVA_NAME_MAX], b[LAVA_NAME_MAX];
        snprintf(a, sizeof a, "%.*s", (int)strlen(names.names[i - 1]) - 4, names.names[i - 1]);
        snprintf(b, sizeof b, "%.*s", (int)strlen(names.names[i]) - 4, names.names[i]);
        assert_true(strcmp(a, b) < 0);
    }
    /* Our extra user theme shows up too; hidden files do not. */
    int extra = 0, hidden = 0;
    for (int i = 0; i < names.count && i < 64; i++) {
        extra += strcmp(names.names[i], "zz-mine.cfg") == 0;
        hidden += names.names[i][0] == '.';
    }
    assert_int_equal(extra, 1);
    assert_int_equal(hidden, 0);
    assert_true(found >= 7);
    assert_int_equal(lava_theme_list(NULL, NULL), found);
}

/* ---- Setup ------------------------------------------------------------------------------- */

static void mkdir_p(const char *path)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", path);
    for (char *p = buf + 1; *p; p++)
        if (*p == '/') {
            *p = '\0';
            mkdir(buf, 0700);
            *p = '/';
        }
    mkdir(buf, 0700);
}

/* Thousands of settings parse in quadratic time in libconfig: past 4096 values the pre-check
   refuses the text, naming the line, before libconfig sees it. An array's elements count. */
static void test_too_many_values(void **state)
{
    (void)state;
    size_t size = 200000;
    char *text = malloc(size);
    assert_non_null(text);
    int used = snprintf(text, size, "name = \"many\";\nbottle = { height = 28.0; radius = [ 5.0 ]; };\n");
    for (int i = 0; i < 5000; i++)
        used += snprintf(text + used, size - (size_t)used, "k%d = 1;\n", i);
    lava_theme t;
    char err[512];
    assert_int_equal(lava_theme_load_string(text, "many.cfg", &t, err, sizeof err, NULL, NULL),
                     -1);
    if (!strstr(err, "many.cfg:4094: more than 4096 settings and values: too many for a theme"))
        fail_msg("'%s'", err);
    used = snprintf(text, size, "name = \"many\";\nbottle = { height = 28.0; radius = [ 5.0 ]; };\n"
                    "extra = [ 1");
    for (int i = 0; i < 5000; i++)
        used += snprintf(text + used, size - (size_t)used, ", 1");
    snprintf(text + used, size - (size_t)used, " ];\n");
    assert_int_equal(lava_theme_load_string(text, "many.cfg", &t, err, sizeof err, NULL, NULL),
                     -1);
    if (!strstr(err, "more than 4096 settings and values"))
        fail_msg("'%s'", err);
    free(text);
}

/* A long $XDG_DATA_DIRS, as NixOS and Guix set it (dozens of entries): a theme in its last
   directory is found, and the not-found message names every directory. */
static void test_many_data_dirs(void **state)
{
    (void)state;
    char data[1024], themes[1100], path[4096], err[8192];
    snprintf(data, sizeof data, "%s/far", xdg_home);
    snprintf(themes, sizeof themes, "%s/lavalamp/themes", data);
    mkdir_p(themes);
    snprintf(path, sizeof path, "%s/far-away.cfg", themes);
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs("name = \"far-away\";\nbottle = { height = 30.0; radius = [ 4.5 ]; };\n", f);
    fclose(f);
    static char dirs[40 * 1100];
    size_t n = 0;
    for (int i = 0; i < 39; i++)
        n += (size_t)snprintf(dirs + n, sizeof dirs - n, "%s/nix-%02d:", xdg_home, i);
    snprintf(dirs + n, sizeof dirs - n, "%s", data);
    const char *was = getenv("XDG_DATA_DIRS");
    char kept[600];
    snprintf(kept, sizeof kept, "%s", was ? was : "");
    setenv("XDG_DATA_DIRS", dirs, 1);
    char found[4096];
    int rc = lava_theme_find("far-away", found, sizeof found, err, sizeof err);
    int missing = lava_theme_find("no-such-theme", found + 2048, 2048, err, sizeof err);
    setenv("XDG_DATA_DIRS", kept, 1);
    unlink(path);
    rmdir(themes);
    snprintf(themes, sizeof themes, "%s/lavalamp", data);
    rmdir(themes);
    rmdir(data);
    assert_int_equal(rc, 0);
    assert_string_equal(found, path);
    assert_int_equal(missing, -1);
    char last[1100];
    snprintf(last, sizeof last, "%s/nix-38/lavalamp/themes", xdg_home);
    assert_non_null(strstr(err, last));
}

static void remove_user_themes(void)
{
    char p[1024];
    const char *files[] = { "astro.cfg", "zz-mine.cfg", ".hidden.cfg" };
    for (int i = 0; i < 3; i++) {
        snprintf(p, sizeof p, "%s/%s", user_themes, files[i]);
        unlink(p);
    }
    rmdir(user_themes);
    snprintf(p, sizeof p, "%s/lavalamp", xdg_home);
    rmdir(p);
    rmdir(xdg_home);
}

int main(void)
{
    /* Before any lookup: our own config home, with an astro.cfg that overrides the shipped
       one, and no system data dirs to interfere. */
    snprintf(xdg_home, sizeof xdg_home, "/tmp/lava-theme-xdg-XXXXXX");
    if (!mkdtemp(xdg_home)) {
        perror("mkdtemp");
        return 1;
    }
    snprintf(user_themes, sizeof user_themes, "%s/lavalamp/themes", xdg_home);
    mkdir_p(user_themes);
    char p[1024], data_dirs[600];
    snprintf(p, sizeof p, "%s/astro.cfg", user_themes);
    FILE *f = fopen(p, "w");
    if (!f)
        return 1;
    fputs("name = \"astro\";\ndescription = \"my own astro\";\n"
          "bottle = { height = 30.0; radius = [ 4.5 ]; };\n", f);
    fclose(f);
    snprintf(p, sizeof p, "%s/zz-mine.cfg", user_themes);
    f = fopen(p, "w");
    if (!f)
        return 1;
    fputs("name = \"zz-mine\";\nbottle = { height = 30.0; radius = [ 4.5 ]; };\n", f);
    fclose(f);
    snprintf(p, sizeof p, "%s/.hidden.cfg", user_themes);
    f = fopen(p, "w");
    if (f)
        fclose(f);
    snprintf(data_dirs, sizeof data_dirs, "%s/no-data", xdg_home);
    setenv("XDG_CONFIG_HOME", xdg_home, 1);
    setenv("XDG_DATA_DIRS", data_dirs, 1);

    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_shipped_themes_load),
        cmocka_unit_test(test_shipped_shapes),
        cmocka_unit_test(test_fixture_errors),
        cmocka_unit_test(test_unknown_keys_warn),
        cmocka_unit_test(test_errors_in_text),
        cmocka_unit_test(test_too_many_values),
        cmocka_unit_test(test_too_many_parameters),
        cmocka_unit_test(test_include_refused),
        cmocka_unit_test(test_file_errors),
        cmocka_unit_test(test_mangled_themes),
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_section_warnings),
        cmocka_unit_test(test_polynomials),
        cmocka_unit_test(test_volume),
        cmocka_unit_test(test_lamp),
        cmocka_unit_test(test_find_and_list),
        cmocka_unit_test(test_many_data_dirs),
    };
    int failed = cmocka_run_group_tests(tests, NULL, NULL);
    remove_user_themes();
    return failed;
}
