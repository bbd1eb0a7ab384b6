/* Parameter resolution: defaults, then the theme's group, then --set; every value checked
   against the descriptor, with FILE:LINE for theme mistakes and the option for CLI ones. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <string.h>

#include "params.h"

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

static void test_command_line_errors(void **state)
{
    (void)state;
    struct { lava_setting s; const char *needle; } cases[] = {
        {setting("nope", "1"), "--set nope=1: backend 'demo' has no parameter 'nope' (it has: "
                               "particles, bond_strength, sticky, grid_cell, iso_threshold)"},
        {setting("particles", "0"), "--set particles=0: particles must be a whole number "
                                    "between 1 and 20000, got 0"},
        {setting("particles", "2.5"), "must be a whole number"},
        {setting("bond_strength", "-1"), "between 0 and 1e+06, got -1"},
        {setting("sticky", "2"), "must be 0 or 1, got 2"},
        {setting("grid_cell", "99"), "grid_cell must be between 0 and 5"},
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
