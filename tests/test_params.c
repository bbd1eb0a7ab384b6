/* Parameter resolution: defaults, then the --quality preset, then the theme's group, then
   --set; every value checked against the descriptor, with FILE:LINE for theme mistakes, the
   option for CLI ones and backend, level and key for a broken preset. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "params.h"
#include "plugin.h"

static const lava_param_desc demo_params[] = {
    {"particles", "wax particles", LAVA_PARAM_INT, 1, 20000, 1500, 0},
    {"bond_strength", "bond strength", LAVA_PARAM_FLOAT, 0, 1e6, 2.0, 1},
    {"sticky", "a switch", LAVA_PARAM_BOOL, 0, 1, 0, 0},
};

static const lava_backend demo = {
    .abi_major = LAVA_ABI_MAJOR, .abi_minor = LAVA_ABI_MINOR,
    .struct_size = sizeof(lava_backend), .name = "demo", .description = "",
    .params = demo_params, .param_count = 3,
};

static const char theme_text[] =
    "name = \"t\";\n"
    "bottle = { height = 28.0; radius = [ 4.0 ]; };\n"
    "parameters = {\n"
    "  demo = {\n"
    "    particles = 900;\n"          /* line 5 */
    "    no_such = 1.0;\n"            /* line 6 */
    "    grid_cell = 0.4;\n"          /* line 7 */
    "  };\n"
    "  other = { particles = 3; };\n"
    "};\n";

static char warned[1024];
static void catch_warning(void *user, const char *msg)
{
    (void)user;
    snprintf(warned, sizeof warned, "%s", msg);
}

static lava_setting setting(const char *key, const char *value)
{
    lava_setting s;
    memset(&s, 0, sizeof s);
    snprintf(s.key, sizeof s.key, "%s", key);
    snprintf(s.value, sizeof s.value, "%s", value);
    snprintf(s.origin, sizeof s.origin, "--set %s=%s", key, value);
    return s;
}

static void load(lava_theme *t, const char *text)
{
    char err[1024];
    if (lava_theme_load_string(text, "mine.cfg", t, err, sizeof err, NULL, NULL) != 0)
        fail_msg("theme did not load: %s", err);
}

static void test_defaults(void **state)
{
    (void)state;
    lava_param_values v;
    char err[1024];
    assert_int_equal(lava_params_resolve(&demo, NULL, NULL, 0, &v, err, sizeof err, NULL,
                                         NULL), 0);
    assert_true(v.backend[0] == 1500 && v.backend[1] == 2.0 && v.backend[2] == 0);
    assert_true(v.host[LAVA_HOST_GRID_CELL] == lava_host_params[LAVA_HOST_GRID_CELL].def);
}

static void test_theme_then_command_line(void **state)
{
    (void)state;
    static lava_theme t;
    load(&t, theme_text);
    lava_param_values v;
    char err[1024];
    warned[0] = '\0';
    assert_int_equal(lava_params_resolve(&demo, &t, NULL, 0, &v, err, sizeof err,
                                         catch_warning, NULL), 0);
    assert_true(v.backend[0] == 900);
    assert_true(v.host[LAVA_HOST_GRID_CELL] == 0.4);
    assert_non_null(strstr(warned, "mine.cfg:6: backend 'demo' has no parameter 'no_such'"));

    lava_setting sets[] = {setting("particles", "1200"), setting("iso_threshold", "0.6")};
    assert_int_equal(lava_params_resolve(&demo, &t, sets, 2, &v, err, sizeof err, NULL, NULL),
                     0);
    assert_true(v.backend[0] == 1200);
    assert_true(v.host[LAVA_HOST_ISO_THRESHOLD] == 0.6);
}

static void test_theme_out_of_range(void **state)
{
    (void)state;
    static lava_theme t;
    load(&t, "name = \"t\";\nbottle = { height = 28.0; radius = [ 4.0 ]; };\n"
             "parameters = { demo = {\n particles = 50000; }; };\n");
    lava_param_values v;
    char err[1024];
    assert_int_equal(lava_params_resolve(&demo, &t, NULL, 0, &v, err, sizeof err, NULL, NULL),
                     -1);
    assert_non_null(strstr(err, "mine.cfg:4: parameters.demo.particles"));
    assert_non_null(strstr(err, "between 1 and 20000, got 50000"));
}

/* A backend with presets for three of the four levels (none for high). */
static const lava_preset_value demo_low[] = {{"particles", 300}, {"grid_cell", 0.8}};
static const lava_preset_value demo_medium[] = {{"particles", 1000}};
static const lava_preset_value demo_ultra[] = {{"particles", 9000}, {"bond_strength", 7},
                                               {"sticky", 1}};
static const lava_quality_preset demo_presets[] = {
    {"low", demo_low, 2}, {"medium", demo_medium, 1}, {"ultra", demo_ultra, 3}};

static lava_backend with_presets(const lava_quality_preset *presets, uint32_t count)
{
    lava_backend b = demo;
    b.presets = presets;
    b.preset_count = count;
    return b;
}

/* What --list-backends prints of a backend's levels (free it). */
static char *presets_text(const lava_backend *b)
{
    char *text = NULL;
    size_t len = 0;
    FILE *f = open_memstream(&text, &len);
    assert_non_null(f);
    lava_params_print_presets(f, b, "  ");
    fclose(f);
    return text;
}

static void test_quality_presets(void **state)
{
    (void)state;
    lava_backend b = with_presets(demo_presets, 3);
    lava_param_values v;
    char err[1024];
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_LOW, NULL, NULL, 0, &v, err,
                                                 sizeof err, NULL, NULL), 0);
    assert_true(v.backend[0] == 300 && v.backend[1] == 2.0 && v.backend[2] == 0);
    assert_true(v.host[LAVA_HOST_GRID_CELL] == 0.8);
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_ULTRA, NULL, NULL, 0, &v, err,
                                                 sizeof err, NULL, NULL), 0);
    assert_true(v.backend[0] == 9000 && v.backend[1] == 7 && v.backend[2] == 1);
    assert_true(v.host[LAVA_HOST_GRID_CELL] == lava_host_params[LAVA_HOST_GRID_CELL].def);

    /* A level the backend does not list, and a backend with no presets (ABI 1.0), run at
       the descriptor defaults. */
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_HIGH, NULL, NULL, 0, &v, err,
                                                 sizeof err, NULL, NULL), 0);
    assert_true(v.backend[0] == 1500 && v.backend[1] == 2.0);
    assert_null(lava_params_preset(&b, LAVA_QUALITY_HIGH));
    assert_int_equal(lava_params_resolve_quality(&demo, LAVA_QUALITY_ULTRA, NULL, NULL, 0, &v,
                                                 err, sizeof err, NULL, NULL), 0);
    assert_true(v.backend[0] == 1500);

    /* The plain call is the default level: medium for a backend that names none. */
    lava_param_values plain, level;
    assert_int_equal(lava_params_default_quality(&b), LAVA_QUALITY_MEDIUM);
    assert_int_equal(lava_params_resolve(&b, NULL, NULL, 0, &plain, err, sizeof err, NULL,
                                         NULL), 0);
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_MEDIUM, NULL, NULL, 0,
                                                 &level, err, sizeof err, NULL, NULL), 0);
    assert_true(plain.backend[0] == 1000);
    assert_memory_equal(plain.backend, level.backend, 3 * sizeof plain.backend[0]);
    assert_memory_equal(plain.host, level.host, sizeof plain.host);
}

/* A backend that names its default level (ABI 1.3) runs at it without --quality, and
   --list-backends marks it; an asked-for level still wins. */
static void test_backend_default_quality(void **state)
{
    (void)state;
    lava_backend b = with_presets(demo_presets, 3);
    b.default_quality = "low";
    assert_int_equal(lava_params_default_quality(&b), LAVA_QUALITY_LOW);
    lava_param_values plain, by_sentinel, medium;
    char err[1024];
    assert_int_equal(lava_params_resolve(&b, NULL, NULL, 0, &plain, err, sizeof err, NULL,
                                         NULL), 0);
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_BACKEND_DEFAULT, NULL, NULL,
                                                 0, &by_sentinel, err, sizeof err, NULL,
                                                 NULL), 0);
    assert_true(plain.backend[0] == 300 && plain.host[LAVA_HOST_GRID_CELL] == 0.8);
    assert_memory_equal(plain.backend, by_sentinel.backend, 3 * sizeof plain.backend[0]);
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_MEDIUM, NULL, NULL, 0,
                                                 &medium, err, sizeof err, NULL, NULL), 0);
    assert_true(medium.backend[0] == 1000);
    assert_ptr_equal(lava_params_preset(&b, LAVA_QUALITY_BACKEND_DEFAULT), &demo_presets[0]);

    char *text = presets_text(&b);
    assert_non_null(strstr(text, "  low (default): particles=300"));
    assert_non_null(strstr(text, "  medium: particles=1000\n"));
    free(text);
}

static void test_quality_then_theme_then_command_line(void **state)
{
    (void)state;
    lava_backend b = with_presets(demo_presets, 3);
    static lava_theme t;
    load(&t, theme_text);     /* particles = 900, grid_cell = 0.4 */
    lava_param_values v;
    char err[1024];
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_ULTRA, &t, NULL, 0, &v, err,
                                                 sizeof err, NULL, NULL), 0);
    assert_true(v.backend[0] == 900);                  /* theme over preset */
    assert_true(v.backend[1] == 7 && v.backend[2] == 1); /* preset over default */
    assert_true(v.host[LAVA_HOST_GRID_CELL] == 0.4);
    lava_setting sets[] = {setting("particles", "1200"), setting("bond_strength", "3")};
    assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_ULTRA, &t, sets, 2, &v, err,
                                                 sizeof err, NULL, NULL), 0);
    assert_true(v.backend[0] == 1200 && v.backend[1] == 3); /* --set over both */
    assert_true(v.backend[2] == 1);
}

static void test_broken_presets(void **state)
{
    (void)state;
    static const lava_preset_value unknown[] = {{"no_such", 1}};
    static const lava_preset_value too_many[] = {{"particles", 50000}};
    static const lava_preset_value no_key[] = {{NULL, 1}};
    struct { lava_quality_preset preset; const char *needle; } cases[] = {
        {{"low", unknown, 1}, "backend 'demo': quality 'low' sets 'no_such', which is no "
                              "parameter"},
        {{"low", too_many, 1}, "backend 'demo': quality 'low': particles must be a whole "
                               "number between 1 and 20000, got 50000"},
        {{"low", no_key, 1}, "quality 'low' sets '(null)'"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        lava_backend b = with_presets(&cases[i].preset, 1);
        lava_param_values v;
        char err[1024] = "";
        assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_LOW, NULL, NULL, 0, &v,
                                                     err, sizeof err, NULL, NULL), -1);
        if (!strstr(err, cases[i].needle))
            fail_msg("case %zu: '%s' lacks '%s'", i, err, cases[i].needle);
        /* Other levels are not affected by one broken preset. */
        assert_int_equal(lava_params_resolve_quality(&b, LAVA_QUALITY_MEDIUM, NULL, NULL, 0, &v,
                                                     err, sizeof err, NULL, NULL), 0);
    }
}

static void test_print_presets(void **state)
{
    (void)state;
    lava_backend b = with_presets(demo_presets, 3);
    char *text = presets_text(&b);
    assert_non_null(strstr(text, "  low: particles=300 grid_cell=0.8\n"));
    assert_non_null(strstr(text, "  ultra: particles=9000 bond_strength=7 sticky=1\n"));
    assert_null(strstr(text, "high"));
    assert_non_null(strstr(text, "  medium (default): particles=1000\n"));
    free(text);
}

/* Every shipped backend names all four levels, each resolves, and the levels differ. */
typedef struct shipped {
    int backends, checked;
    char failure[1024];
} shipped;

static void check_shipped(void *user, const lava_plugin *plugin)
{
    shipped *s = user;
    const lava_backend *b = &plugin->backend;
    s->backends++;
    lava_param_values v[LAVA_QUALITY_COUNT];
    char err[1024];
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
        if (!lava_params_preset(b, (lava_quality)q)) {
            snprintf(s->failure, sizeof s->failure, "%s has no '%s' preset", b->name,
                     lava_cli_quality_name((lava_quality)q));
            return;
        }
        if (lava_params_resolve_quality(b, (lava_quality)q, NULL, NULL, 0, &v[q], err,
                                        sizeof err, NULL, NULL) != 0) {
            memcpy(s->failure, err, sizeof s->failure);
            return;
        }
    }
    if (!b->default_quality) {
        snprintf(s->failure, sizeof s->failure, "%s names no default level", b->name);
        return;
    }
    /* The default level is the descriptor's defaults, so the backend's unit tests (which
       create it at those) test what users run. */
    lava_param_values defaults;
    for (uint32_t i = 0; i < b->param_count; i++)
        defaults.backend[i] = b->params[i].def;
    for (int i = 0; i < LAVA_HOST_PARAM_COUNT; i++)
        defaults.host[i] = lava_host_params[i].def;
    const lava_param_values *d = &v[lava_params_default_quality(b)];
    if (memcmp(d->backend, defaults.backend, b->param_count * sizeof(double)) != 0 ||
        memcmp(d->host, defaults.host, sizeof d->host) != 0) {
        snprintf(s->failure, sizeof s->failure, "%s: its default level '%s' is not its "
                 "descriptor's defaults", b->name, b->default_quality);
        return;
    }
    if (memcmp(v[LAVA_QUALITY_LOW].backend, v[LAVA_QUALITY_ULTRA].backend,
               b->param_count * sizeof(double)) == 0) {
        snprintf(s->failure, sizeof s->failure, "%s: low and ultra are the same", b->name);
        return;
    }
    s->checked++;
}

static void test_shipped_presets(void **state)
{
    (void)state;
    shipped s = {0, 0, ""};
    lava_plugin_list(NULL, check_shipped, NULL, &s);
    if (s.failure[0])
        fail_msg("%s", s.failure);
    assert_true(s.backends >= 3);
    assert_int_equal(s.checked, s.backends);
}

static void test_command_line_errors(void **state)
{
    (void)state;
    struct { lava_setting s; const char *needle; } cases[] = {
        {setting("nope", "1"), "--set nope=1: backend 'demo' has no parameter 'nope' (it has: "
                               "particles, bond_strength, sticky, grid_cell, iso_threshold, room_temperature)"},
        {setting("particles", "0"), "--set particles=0: particles must be a whole number "
                                    "between 1 and 20000, got 0"},
        {setting("particles", "2.5"), "must be a whole number"},
        {setting("bond_strength", "-1"), "between 0 and 1e+06, got -1"},
        {setting("sticky", "2"), "must be 0 or 1, got 2"},
        {setting("grid_cell", "99"), "grid_cell must be between 0 and 2"},
        {setting("iso_threshold", "1e999"), "is not a number"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        lava_param_values v;
        char err[1024] = "";
        assert_int_equal(lava_params_resolve(&demo, NULL, &cases[i].s, 1, &v, err, sizeof err,
                                             NULL, NULL), -2);
        if (!strstr(err, cases[i].needle))
            fail_msg("case %zu: '%s' lacks '%s'", i, err, cases[i].needle);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_theme_then_command_line),
        cmocka_unit_test(test_theme_out_of_range),
        cmocka_unit_test(test_command_line_errors),
        cmocka_unit_test(test_quality_presets),
        cmocka_unit_test(test_backend_default_quality),
        cmocka_unit_test(test_quality_then_theme_then_command_line),
        cmocka_unit_test(test_broken_presets),
        cmocka_unit_test(test_print_presets),
        cmocka_unit_test(test_shipped_presets),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
