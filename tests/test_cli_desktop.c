/* The desktop options: xscreensaver's single-dash forms next to the -B -D -G -P -T
   shorthands, window ids in hex and decimal, --delay as a frame cap, the widget and saver
   modes, --monitor and --start, and the flags every GL hack is given, accepted harmlessly. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <string.h>

#include "cli.h"

#define PARSE(opt, err, ...) parse_args(opt, err, (char *[]){"lavalamp", __VA_ARGS__, NULL})

static int parse_args(lava_options *opt, char *err, char **argv)
{
    int argc = 0;
    while (argv[argc])
        argc++;
    err[0] = '\0';
    return lava_cli_parse(argc, argv, opt, err, 512);
}

static void test_xscreensaver_forms(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "-root", "-fps", "-delay", "20000", "-install", "-visual",
                           "best", "-mono"), 0);
    assert_int_equal(o.mode, LAVA_MODE_FOREIGN);
    assert_true(o.root);
    assert_int_equal(o.window_id, 0);
    assert_true(o.fps);
    assert_int_equal(o.delay_us, 20000);
    assert_true(o.rate == 50.0 && o.rate_given);

    assert_int_equal(PARSE(&o, err, "--root", "--fps", "--delay", "0"), 0);
    assert_int_equal(o.mode, LAVA_MODE_FOREIGN);
    assert_true(o.rate == 1000.0);

    assert_int_equal(PARSE(&o, err, "-window-id", "0x1a00003"), 0);
    assert_int_equal(o.mode, LAVA_MODE_FOREIGN);
    assert_int_equal(o.window_id, 0x1a00003);
    assert_false(o.root);
    assert_int_equal(PARSE(&o, err, "--window-id", "27262979"), 0);
    assert_int_equal(o.window_id, 27262979);

    /* -window is xscreensaver's "in a window of your own". */
    assert_int_equal(PARSE(&o, err, "-root", "-window"), 0);
    assert_int_equal(o.mode, LAVA_MODE_WINDOW);
    assert_int_equal(PARSE(&o, err, "-display", ":7", "-geometry", "300x450"), 0);
    assert_string_equal(o.display, ":7");
    assert_int_equal(o.width, 300);
}

static void test_shorthands_untouched(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    /* The shorthands keep their meaning next to the single-dash forms, and a value that
       looks like one of those forms is still a value. */
    assert_int_equal(PARSE(&o, err, "-root", "-P", "900", "-T0.5", "-B", "2"), 0);
    assert_int_equal(o.set_count, 3);
    assert_true(o.sets[0].by_role && o.sets[0].role == LAVA_ROLE_AMOUNT);
    assert_string_equal(o.sets[0].value, "900");
    assert_string_equal(o.sets[1].key, "iso_threshold");
    assert_true(o.sets[2].by_role && o.sets[2].role == LAVA_ROLE_BOND_STRENGTH);
    assert_int_equal(PARSE(&o, err, "--theme", "-root"), 0);
    assert_string_equal(o.theme, "-root");
    assert_int_equal(o.mode, LAVA_MODE_WINDOW);
    /* Only the daemon's words are rewritten: other single-dash words stay errors. */
    assert_int_equal(PARSE(&o, err, "-theme", "jet"), -1);
    assert_int_equal(PARSE(&o, err, "-rooted"), -1);
}

static void test_window_ids(void **state)
{
    (void)state;
    unsigned long id = 7;
    assert_int_equal(lava_cli_window_id("0x1A00003", &id), 0);
    assert_int_equal(id, 0x1a00003);
    assert_int_equal(lava_cli_window_id("4194311", &id), 0);
    assert_int_equal(id, 4194311);
    const char *bad[] = { "", "0", "0x", "0x0", "-5", "12abc", "0xfffffffff", "99999999999",
                          " 12", "root" };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        assert_int_equal(lava_cli_window_id(bad[i], &id), -1);
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "--window-id", "nope"), -1);
    assert_non_null(strstr(err, "--window-id nope"));
}

static void test_modes_and_values(void **state)
{
    (void)state;
    lava_options o;
    char err[512];
    assert_int_equal(PARSE(&o, err, "--widget", "--on-top"), 0);
    assert_int_equal(o.mode, LAVA_MODE_WIDGET);
    assert_true(o.on_top);
    assert_false(o.rate_given);
    assert_true(o.rate == 30.0);
    /* --saver alone is the fullscreen saver; with --window it stays in a window. */
    assert_int_equal(PARSE(&o, err, "--saver"), 0);
    assert_int_equal(o.mode, LAVA_MODE_FULLSCREEN);
    assert_true(o.saver);
    assert_int_equal(PARSE(&o, err, "--window", "--saver"), 0);
    assert_int_equal(o.mode, LAVA_MODE_WINDOW);

    assert_int_equal(PARSE(&o, err, "--delay", "-1"), -1);
    assert_non_null(strstr(err, "--delay -1"));
    assert_int_equal(PARSE(&o, err, "--delay", "2000000"), 0);
    assert_true(o.rate == 1.0);

    assert_int_equal(PARSE(&o, err, "--headless"), 0);
    assert_int_equal(o.quality, LAVA_QUALITY_BACKEND_DEFAULT);
    char *levels[] = { "low", "medium", "high", "ultra" };
    for (int i = 0; i < 4; i++) {
        assert_int_equal(PARSE(&o, err, "--quality", levels[i]), 0);
        assert_int_equal(o.quality, i);
        assert_string_equal(lava_cli_quality_name(o.quality), levels[i]);
    }
    assert_int_equal(PARSE(&o, err, "--quality", "max"), -1);
    assert_non_null(strstr(err, "--quality max"));
    assert_int_equal(PARSE(&o, err, "--count", "300"), 0);
    assert_int_equal(o.count, 300);
    assert_int_equal(PARSE(&o, err, "--headless"), 0);
    assert_int_equal(o.count, 0);
    assert_int_equal(PARSE(&o, err, "--count", "0"), -1);
    assert_non_null(strstr(err, "--count 0"));
    assert_int_equal(PARSE(&o, err, "--visual", ""), -1);
    assert_int_equal(PARSE(&o, err, "-window-id"), -1);
    assert_non_null(strstr(err, "--window-id"));

    /* Every monitor unless one is named; the start follows the mode unless asked. */
    assert_int_equal(PARSE(&o, err, "--fullscreen"), 0);
    assert_int_equal(o.monitor, -1);
    assert_int_equal(o.start, LAVA_START_DEFAULT);
    assert_int_equal(PARSE(&o, err, "--fullscreen", "--monitor", "1", "--start", "cold"), 0);
    assert_int_equal(o.monitor, 1);
    assert_int_equal(o.start, LAVA_START_COLD);
    assert_int_equal(PARSE(&o, err, "--headless", "--start", "warm"), 0);
    assert_int_equal(o.start, LAVA_START_WARM);
    assert_int_equal(PARSE(&o, err, "--monitor", "16"), -1);
    assert_non_null(strstr(err, "--monitor 16: expected a monitor number from 0 to 15"));
    assert_int_equal(PARSE(&o, err, "--start", "hot"), -1);
    assert_non_null(strstr(err, "--start hot: expected cold or warm"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_xscreensaver_forms),
        cmocka_unit_test(test_shorthands_untouched),
        cmocka_unit_test(test_window_ids),
        cmocka_unit_test(test_modes_and_values),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
