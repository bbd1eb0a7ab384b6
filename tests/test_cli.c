/* Command-line parsing: every option lands in lava_options, bad values give a message that
   names the option, and --output patterns expand as documented. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "app.h"
#include "cli.h"
#include "scene.h"

#define PARSE(opt, err, ...) parse_args(opt, err, (char *[]){"lavalamp", __VA_ARGS__, NULL})

static int parse_args(lava_options *opt, char *err, char **argv)
{
    int argc = 0;
    while (argv[argc])
        argc++;
    return lava_cli_parse(argc, argv, opt, err, 512);
}

static void test_defaults(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    char *argv[] = {"lavalamp", NULL};
    assert_int_equal(lava_cli_parse(1, argv, &o, err, sizeof err), 0);
    assert_int_equal(o.mode, LAVA_MODE_WINDOW);
    assert_null(o.theme);
    assert_null(o.backend);
    assert_int_equal(o.set_count, 0);
    assert_true(o.time_scale == 1.0);
    assert_true(o.rate == 30.0);
    assert_int_equal(o.frames, 0);
}

static void test_everything(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "--theme", "jet", "--backend", "particles", "--seed", "42",
                           "--headless", "--frames", "12", "--size", "256x512", "--output",
                           "out-%04d.png", "--fps", "--time-scale", "2.5", "--diagnostics",
                           "--rate", "60", "--stats", "s.csv", "--set", "particles=900",
                           "-B3.5", "-P", "1200"), 0);
    assert_string_equal(o.theme, "jet");
    assert_string_equal(o.backend, "particles");
    assert_true(o.seed == 42);
    assert_int_equal(o.mode, LAVA_MODE_HEADLESS);
    assert_int_equal(o.frames, 12);
    assert_int_equal(o.width, 256);
    assert_int_equal(o.height, 512);
    assert_string_equal(o.output, "out-%04d.png");
    assert_true(o.fps && o.diagnostics);
    assert_true(o.time_scale == 2.5 && o.rate == 60.0);
    assert_string_equal(o.stats, "s.csv");
    assert_int_equal(o.set_count, 3);
    assert_string_equal(o.sets[0].key, "particles");
    assert_string_equal(o.sets[0].value, "900");
    assert_true(o.sets[1].by_role && o.sets[1].role == LAVA_ROLE_BOND_STRENGTH);
    assert_string_equal(o.sets[1].key, "");
    assert_string_equal(o.sets[1].value, "3.5");
    assert_string_equal(o.sets[1].origin, "-B3.5");
    assert_true(o.sets[2].by_role && o.sets[2].role == LAVA_ROLE_AMOUNT);
    assert_string_equal(o.sets[2].value, "1200");
}

static void test_shorthands(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "-B1", "-D2", "-G0.3", "-P500", "-T0.4"), 0);
    /* -G and -T are the surface's own keys; -B -D -P name roles, whatever the backend's keys. */
    const char *keys[] = {"", "", "grid_cell", "", "iso_threshold"};
    const int by_role[] = {1, 1, 0, 1, 0};
    const lava_param_role roles[] = {LAVA_ROLE_BOND_STRENGTH, LAVA_ROLE_SPLIT_DISTANCE, 0,
                                     LAVA_ROLE_AMOUNT, 0};
    assert_int_equal(o.set_count, 5);
    for (int i = 0; i < 5; i++) {
        assert_string_equal(o.sets[i].key, keys[i]);
        assert_int_equal(o.sets[i].by_role, by_role[i]);
        if (by_role[i])
            assert_int_equal(o.sets[i].role, roles[i]);
    }
}

static void test_geometry(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "--geometry", "320x480+10-20"), 0);
    assert_int_equal(o.width, 320);
    assert_int_equal(o.height, 480);
    assert_true(o.has_position);
    assert_int_equal(o.x, 10);
    assert_int_equal(o.y, -20);
    assert_int_equal(PARSE(&o, err, "--geometry", "640x480", "--fullscreen"), 0);
    assert_false(o.has_position);
    assert_int_equal(o.mode, LAVA_MODE_FULLSCREEN);
}

/* Each bad input is refused with a message naming what the user typed. */
static void test_errors(void **state)
{
    (void)state;
    struct { char *args[4]; const char *needle; } cases[] = {
        {{"--bogus"}, "--bogus: unknown option"},
        {{"-Q"}, "-Q: unknown option"},
        {{"--size", "12x5000"}, "--size 12x5000"},
        {{"--size", "300"}, "--size 300"},
        {{"--geometry", "300x400+5"}, "--geometry 300x400+5"},
        {{"--frames", "0"}, "--frames 0"},
        {{"--frames", "ten"}, "--frames ten"},
        {{"--seed", "-3"}, "--seed -3"},
        {{"--seed", "99999999999999999999999"}, "--seed"},
        {{"--time-scale", "0"}, "0.01 to 1000"},
        {{"--rate", "nan"}, "--rate nan"},
        {{"--output", "picture.jpg"}, "must end in .png"},
        {{"--output", "a%d-%d.png"}, "at most one %d"},
        {{"--output", "a%s.png"}, "at most one %d"},
        {{"--set", "particles"}, "expected KEY=VALUE"},
        {{"--set", "particles=many"}, "'many' is not a number"},
        {{"--set", "Bad-Key=1"}, "a-z, 0-9 and _"},
        {{"-P"}, "-P: expects a value"},
        {{"--theme"}, "--theme: expects a value"},
        {{"--backend", "../evil"}, "--backend ../evil"},
        {{"stray"}, "stray: unexpected argument"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        lava_options o;
        char err[512] = "";
        char *argv[6] = {"lavalamp"};
        int argc = 1;
        for (int k = 0; k < 4 && cases[i].args[k]; k++)
            argv[argc++] = cases[i].args[k];
        assert_int_equal(lava_cli_parse(argc, argv, &o, err, sizeof err), -1);
        if (!strstr(err, cases[i].needle))
            fail_msg("case %zu: message '%s' lacks '%s'", i, err, cases[i].needle);
    }
}

/* --quality takes the four level names; anything else is refused by name, listing them, and
   the program exits 2 (a bad command line) before opening anything. */
static void test_quality(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "--headless"), 0);
    assert_int_equal(o.quality, LAVA_QUALITY_BACKEND_DEFAULT);
    const char *const levels[] = {"low", "medium", "high", "ultra"};
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
        assert_int_equal(PARSE(&o, err, "--quality", (char *)levels[q]), 0);
        assert_int_equal(o.quality, q);
        assert_string_equal(lava_cli_quality_name(o.quality), levels[q]);
    }
    assert_int_equal(PARSE(&o, err, "--quality", "Ultra"), -1);
    assert_non_null(strstr(err, "--quality Ultra: expected low, medium, high or ultra"));

    char path[] = "/tmp/test_cli-XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    fflush(stderr);
    int saved = dup(2);
    dup2(fd, 2);
    char *argv[] = {"lavalamp", "--headless", "--quality", "max", NULL};
    int status = lava_app_main(4, argv);
    fflush(stderr);
    dup2(saved, 2);
    close(saved);
    char text[2048] = "";
    ssize_t got = pread(fd, text, sizeof text - 1, 0);
    close(fd);
    unlink(path);
    assert_int_equal(status, 2);
    assert_true(got > 0);
    assert_non_null(strstr(text, "--quality max: expected low, medium, high or ultra"));
}

/* --look takes a look and any of its effects to leave out, named after it; each effect only
   after a look that has it. */
static void test_looks(void **state)
{
    (void)state;
    lava_options o;
    char err[512], name[64];
    assert_int_equal(PARSE(&o, err, "--headless"), 0);
    assert_int_equal(o.look, LAVA_CLI_LOOK_AUTO);
    assert_int_equal(o.look_off, 0);
    assert_int_equal(PARSE(&o, err, "--look", "lit"), 0);
    assert_int_equal(o.look, LAVA_LOOK_LIT);
    assert_int_equal(o.look_off, 0);
    assert_int_equal(PARSE(&o, err, "--look", "full-bloom-lens"), 0);
    assert_int_equal(o.look, LAVA_LOOK_FULL);
    assert_int_equal(o.look_off, LAVA_EFFECT_BLOOM | LAVA_EFFECT_LENS);
    lava_cli_look_describe(o.look, o.look_off, name, sizeof name);
    assert_string_equal(name, "full-lens-bloom");
    assert_int_equal(PARSE(&o, err, "--look", "lit-room"), 0);
    assert_int_equal(o.look_off, LAVA_EFFECT_ROOM);
    struct { const char *arg, *needle; } bad[] = {
        {"bright", "--look bright: expected plain, lit or full"},
        {"plain-lens", "the plain look has no lens (lit and up have)"},
        {"lit-bloom", "the lit look has no bloom (full and up have)"},
        {"full-glow", "'glow' is not an effect (lens, room, liquid, bloom)"},
        {"full-", "'' is not an effect"},
        {"Full", "--look Full: expected plain, lit or full"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        assert_int_equal(PARSE(&o, err, "--look", (char *)bad[i].arg), -1);
        if (!strstr(err, bad[i].needle))
            fail_msg("--look %s: message '%s' lacks '%s'", bad[i].arg, err, bad[i].needle);
    }
    /* The ray tracer: headless only, and its own options only with it. */
    assert_int_equal(PARSE(&o, err, "--headless", "--look", "raytrace", "--samples", "16",
                           "--threads", "1"), 0);
    assert_true(o.raytrace);
    assert_int_equal(o.samples, 16);
    assert_int_equal(o.threads, 1);
    assert_int_equal(PARSE(&o, err, "--look", "raytrace"), -1);
    assert_non_null(strstr(err, "headless only"));
    assert_int_equal(PARSE(&o, err, "--headless", "--samples", "4"), -1);
    assert_non_null(strstr(err, "--samples: only with --look raytrace"));
    assert_int_equal(PARSE(&o, err, "--headless", "--look", "raytrace", "--samples", "0"), -1);
    assert_non_null(strstr(err, "1 to 65536"));
    assert_int_equal(PARSE(&o, err, "--headless", "--look", "raytrace", "--look", "lit"), 0);
    assert_false(o.raytrace);
}

static void test_output_names(void **state)
{
    (void)state;
    char name[64];
    assert_int_equal(lava_cli_output_name("f%d.png", 7, name, sizeof name), 0);
    assert_string_equal(name, "f7.png");
    assert_int_equal(lava_cli_output_name("dir/f%05d.png", 42, name, sizeof name), 0);
    assert_string_equal(name, "dir/f00042.png");
    assert_int_equal(lava_cli_output_name("100%%-%d.png", 3, name, sizeof name), 0);
    assert_string_equal(name, "100%-3.png");
    assert_int_equal(lava_cli_output_name("plain.png", 3, name, sizeof name), 0);
    assert_string_equal(name, "plain.png");
    assert_int_equal(lava_cli_output_name("a-very-long-name-%d.png", 1, name, 10), -1);
    assert_int_equal(lava_cli_output_conversions("x%03d.png"), 1);
    assert_int_equal(lava_cli_output_conversions("x%%.png"), 0);
    assert_int_equal(lava_cli_output_conversions("x%3d.png"), -1);
}

static void test_reparse_is_clean(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "--headless", "-P10"), 0);
    assert_int_equal(PARSE(&o, err, "--fps"), 0);
    assert_int_equal(o.mode, LAVA_MODE_WINDOW);
    assert_int_equal(o.set_count, 0);
    assert_true(o.fps);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_defaults),
        cmocka_unit_test(test_everything),
        cmocka_unit_test(test_shorthands),
        cmocka_unit_test(test_geometry),
        cmocka_unit_test(test_errors),
        cmocka_unit_test(test_quality),
        cmocka_unit_test(test_looks),
        cmocka_unit_test(test_output_names),
        cmocka_unit_test(test_reparse_is_clean),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
