/* --xscreensaver-add's edit of ~/.xscreensaver: the lamp goes first in the programs list and
   every other byte stays; a second run changes nothing; a user without the file gets the
   defaults' list with the lamp first; no list, no change. (tests/xscreensaver.sh has the
   real daemon run it from a fresh account.) */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "xscreensaver.h"

#define ENTRY "\t\t\t\t\t\t\t      \\\n  GL: \t\t\t\tlavalamp --root\t\t\t    \\n\\\n"

#define TEMPDIR_NAME "xss"
#include "support/tempdir.h"

static char *read_text(const char *path)
{
    static char buf[8192];
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t n = fread(buf, 1, sizeof buf - 1, f);
    buf[n] = '\0';
    fclose(f);
    return buf;
}

static void test_existing_file(void **state)
{
    (void)state;
    char path[128], msg[4096];
    snprintf(path, sizeof path, "%s/.xscreensaver", dir);
    const char *before = "# XScreenSaver Preferences File\n"
                         "mode:\t\trandom\n"
                         "programs:\t\t\t\t\t\t\t      \\\n"
                         "\t\t\t\tmaze --root\t\t\t\t    \\n\\\n"
                         "  GL: \t\t\t\tsuperquadrics --root\t\t\t    \\n\\\n"
                         "\n"
                         "pointerPollTime:    0:00:05\n";
    write_text(path, before);
    assert_int_equal(chmod(path, 0640), 0);
    const char *const no_defaults[] = {NULL};
    if (lava_xscreensaver_add(path, no_defaults, "lavalamp", msg, sizeof msg) != 0)
        fail_msg("%s", msg);
    assert_non_null(strstr(msg, "updated"));
    char want[4096];
    size_t head = strlen("# XScreenSaver Preferences File\nmode:\t\trandom\nprograms:");
    snprintf(want, sizeof want, "%.*s%s%s", (int)head, before, ENTRY, before + head);
    assert_string_equal(read_text(path), want);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0640);

    /* Again: listed already, nothing written. */
    assert_int_equal(lava_xscreensaver_add(path, no_defaults, "lavalamp", msg, sizeof msg), 1);
    assert_non_null(strstr(msg, "already lists lavalamp"));
    assert_string_equal(read_text(path), want);
}

/* One entry on the programs line itself, no continuation (as a hand-written file has it). */
static void test_one_line_list(void **state)
{
    (void)state;
    char path[128], msg[4096];
    snprintf(path, sizeof path, "%s/.xscreensaver", dir);
    write_text(path, "programs:\tqix --root\t\\n\nmode: one\n");
    const char *const no_defaults[] = {NULL};
    assert_int_equal(lava_xscreensaver_add(path, no_defaults, "/opt/lava/lavalamp", msg,
                                           sizeof msg), 0);
    assert_string_equal(read_text(path),
                        "programs:\t\t\t\t\t\t\t      \\\n"
                        "  GL: \t\t\t\t/opt/lava/lavalamp --root\t\t\t    \\n\\\n"
                        "\tqix --root\t\\n\nmode: one\n");
}

static void test_fresh_account(void **state)
{
    (void)state;
    char path[128], defaults_path[128], msg[4096];
    snprintf(path, sizeof path, "%s/.xscreensaver", dir);
    snprintf(defaults_path, sizeof defaults_path, "%s/XScreenSaver", dir);
    write_text(defaults_path, "*timeout:\t\t0:10:00\n"
                              "*programs:\t\t\t\t\t\t\t\t      \\\n"
                              "\t\t\t\tmaze --root\t\t\t\t    \\n\\\n"
                              "- GL: \t\t\t\tlavalite --root\t\t\t    \\n\n"
                              "*fade:\t\tTrue\n");
    char missing[128];
    snprintf(missing, sizeof missing, "%s/none", dir);
    const char *const defaults[] = {missing, defaults_path, NULL};
    if (lava_xscreensaver_add(path, defaults, "lavalamp", msg, sizeof msg) != 0)
        fail_msg("%s", msg);
    assert_non_null(strstr(msg, "wrote"));
    const char *got = read_text(path);
    const char *list = strstr(got, "\nprograms:");
    assert_non_null(list);
    assert_string_equal(list + 1, "programs:" ENTRY "\t\t\t\t\t\t\t\t      \\\n"
                                  "\t\t\t\tmaze --root\t\t\t\t    \\n\\\n"
                                  "- GL: \t\t\t\tlavalite --root\t\t\t    \\n\n");
    assert_null(strstr(got, "timeout"));   /* only the list: the rest stays the defaults' */
}

static void test_no_list(void **state)
{
    (void)state;
    char path[128], msg[4096];
    snprintf(path, sizeof path, "%s/.xscreensaver", dir);
    write_text(path, "mode: one\n");
    const char *const no_defaults[] = {NULL};
    assert_int_equal(lava_xscreensaver_add(path, no_defaults, "lavalamp", msg, sizeof msg), -1);
    assert_non_null(strstr(msg, "has no programs list"));
    assert_string_equal(read_text(path), "mode: one\n");
    unlink(path);
    assert_int_equal(lava_xscreensaver_add(path, no_defaults, "lavalamp", msg, sizeof msg), -1);
    assert_non_null(strstr(msg, "is xscreensaver installed?"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_existing_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_one_line_list, setup, teardown),
        cmocka_unit_test_setup_teardown(test_fresh_account, setup, teardown),
        cmocka_unit_test_setup_teardown(test_no_list, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
