/* The widget's settings file: defaults without a file, a round trip through save and load,
   the XDG path, bad values reported with FILE:LINE and never overwritten, an atomic save. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "widget.h"

#define TEMPDIR_NAME "widget"
#include "support/tempdir.h"

static void test_path(void **state)
{
    (void)state;
    char path[4096];
    setenv("XDG_CONFIG_HOME", "/x/config", 1);
    assert_int_equal(lava_widget_path(path, sizeof path), 0);
    assert_string_equal(path, "/x/config/lavalamp/widget.cfg");
    setenv("XDG_CONFIG_HOME", "relative", 1);    /* not absolute: ignored, as XDG says */
    setenv("HOME", "/home/u", 1);
    assert_int_equal(lava_widget_path(path, sizeof path), 0);
    assert_string_equal(path, "/home/u/.config/lavalamp/widget.cfg");
    unsetenv("XDG_CONFIG_HOME");
    unsetenv("HOME");
    assert_int_equal(lava_widget_path(path, sizeof path), -1);
    setenv("HOME", "/home/u", 1);
    assert_int_equal(lava_widget_path(path, 8), -1);
}

static void test_defaults_without_file(void **state)
{
    (void)state;
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/none/widget.cfg", dir);
    lava_widget_settings s;
    memset(&s, 0x55, sizeof s);
    assert_int_equal(lava_widget_load(path, &s, err, sizeof err), 0);
    assert_int_equal(s.width, LAVA_WIDGET_WIDTH);
    assert_int_equal(s.height, LAVA_WIDGET_HEIGHT);
    assert_false(s.has_position);
    assert_string_equal(s.theme, "");
    assert_string_equal(s.backend, "");
    assert_false(s.on_top);
}

static void test_round_trip(void **state)
{
    (void)state;
    char path[512], err[512];
    /* The directories do not exist yet: save makes them. */
    snprintf(path, sizeof path, "%s/a/b/lavalamp/widget.cfg", dir);
    lava_widget_settings s;
    lava_widget_defaults(&s);
    s.x = -40;
    s.y = 1200;
    s.has_position = 1;
    s.width = 240;
    s.height = 480;
    snprintf(s.theme, sizeof s.theme, "/themes/my \"odd\" lamp.cfg");
    snprintf(s.backend, sizeof s.backend, "box2d");
    s.on_top = 1;
    assert_int_equal(lava_widget_save(path, &s, err, sizeof err), 0);
    lava_widget_settings r;
    assert_int_equal(lava_widget_load(path, &r, err, sizeof err), 1);
    assert_int_equal(r.x, -40);
    assert_int_equal(r.y, 1200);
    assert_true(r.has_position);
    assert_int_equal(r.width, 240);
    assert_int_equal(r.height, 480);
    assert_string_equal(r.theme, s.theme);
    assert_string_equal(r.backend, "box2d");
    assert_true(r.on_top);

    /* No position known: none written, none read back. */
    s.has_position = 0;
    assert_int_equal(lava_widget_save(path, &s, err, sizeof err), 0);
    assert_int_equal(lava_widget_load(path, &r, err, sizeof err), 1);
    assert_false(r.has_position);

    /* Nothing but the file is left in its directory (the temporary file was renamed). */
    char parent[512];
    snprintf(parent, sizeof parent, "%s/a/b/lavalamp", dir);
    DIR *d = opendir(parent);
    assert_non_null(d);
    int entries = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (e->d_name[0] != '.')
            entries++;
    closedir(d);
    assert_int_equal(entries, 1);
}

static void test_broken_files(void **state)
{
    (void)state;
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/widget.cfg", dir);
    const struct { const char *text, *needle; } cases[] = {
        { "width = 300;\nheight = ;\n", "widget.cfg:2:" },
        { "width = 300;\nheight = 10;\n", "widget.cfg:2: height must be between 16 and 16384" },
        { "x = 1;\n\nwidth = \"wide\";\n", "widget.cfg:3: width must be a whole number" },
        { "theme = 5;\n", "widget.cfg:1: theme must be a string" },
        { "backend = \"../evil\";\n", "widget.cfg:1: backend \"../evil\"" },
        { "on_top = 1;\n", "widget.cfg:1: on_top must be true or false" },
        { "x = 9999999;\n", "widget.cfg:1: x must be between" },
        /* X's coordinates are 16-bit: 20000 + a width would wrap and hide the widget. */
        { "x = 20000;\n", "widget.cfg:1: x must be between -16383 and 16383" },
        /* libconfig alone reads 4294967396 as 100. */
        { "x = 4294967396;\ny = 0;\n", "widget.cfg:1: number 4294967396 is too large" },
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        write_text(path, cases[i].text);
        lava_widget_settings s;
        err[0] = '\0';
        assert_int_equal(lava_widget_load(path, &s, err, sizeof err), -1);
        if (!strstr(err, cases[i].needle))
            fail_msg("case %zu: '%s' does not contain '%s'", i, err, cases[i].needle);
        /* Broken: the caller gets the defaults, not half a file. */
        assert_int_equal(s.width, LAVA_WIDGET_WIDTH);
        assert_false(s.has_position);
    }
    /* Unknown keys are for newer versions: ignored. A lone x is no position. */
    write_text(path, "future = \"yes\";\nx = 5;\nheight = 500;\n");
    lava_widget_settings s;
    assert_int_equal(lava_widget_load(path, &s, err, sizeof err), 1);
    assert_int_equal(s.height, 500);
    assert_false(s.has_position);
}

/* A directory where the file should be is a message, not "input in flex scanner failed". */
static void test_not_a_file(void **state)
{
    (void)state;
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/widget.cfg", dir);
    assert_int_equal(mkdir(path, 0700), 0);
    lava_widget_settings s;
    assert_int_equal(lava_widget_load(path, &s, err, sizeof err), -1);
    if (!strstr(err, "widget.cfg: cannot read: Is a directory"))
        fail_msg("'%s'", err);
    assert_int_equal(s.width, LAVA_WIDGET_WIDTH);
}

/* A widget dragged to 1x1 and far off the screen: what is saved loads again (clamped), so
   its settings are kept from then on. */
static void test_saves_only_what_loads(void **state)
{
    (void)state;
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/widget.cfg", dir);
    lava_widget_settings s;
    lava_widget_defaults(&s);
    s.width = 1;
    s.height = 1;
    s.x = 100000;
    s.y = -100000;
    s.has_position = 1;
    assert_int_equal(lava_widget_save(path, &s, err, sizeof err), 0);
    lava_widget_settings r;
    if (lava_widget_load(path, &r, err, sizeof err) != 1)
        fail_msg("what was saved does not load: %s", err);
    assert_int_equal(r.width, 16);
    assert_int_equal(r.height, 16);
    assert_int_equal(r.x, 16383);
    assert_int_equal(r.y, -16383);
}

/* One widget per user: a second lock on the same widget.cfg is refused, naming the first's
   pid; closing the first frees it. */
static void test_one_per_user(void **state)
{
    (void)state;
    char path[512], err[512];
    snprintf(path, sizeof path, "%s/lavalamp/widget.cfg", dir);
    int first = lava_widget_lock(path, err, sizeof err);
    if (first < 0)
        fail_msg("%s", err);
    assert_int_equal(lava_widget_lock(path, err, sizeof err), -1);
    char pid[64];
    snprintf(pid, sizeof pid, "the widget is already running (pid %ld)", (long)getpid());
    if (!strstr(err, pid))
        fail_msg("'%s' lacks '%s'", err, pid);
    close(first);
    int again = lava_widget_lock(path, err, sizeof err);
    if (again < 0)
        fail_msg("after the first closed: %s", err);
    close(again);
}

static void test_unwritable(void **state)
{
    (void)state;
    char path[512], err[512];
    /* A file where the directory should be: a message naming it. */
    snprintf(path, sizeof path, "%s/blocker", dir);
    write_text(path, "x");
    snprintf(path, sizeof path, "%s/blocker/lavalamp/widget.cfg", dir);
    lava_widget_settings s;
    lava_widget_defaults(&s);
    err[0] = '\0';
    assert_int_equal(lava_widget_save(path, &s, err, sizeof err), -1);
    assert_non_null(strstr(err, "blocker"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_path),
        cmocka_unit_test_setup_teardown(test_defaults_without_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_broken_files, setup, teardown),
        cmocka_unit_test_setup_teardown(test_not_a_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_saves_only_what_loads, setup, teardown),
        cmocka_unit_test_setup_teardown(test_one_per_user, setup, teardown),
        cmocka_unit_test_setup_teardown(test_unwritable, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
