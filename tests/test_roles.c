/* The core names no backend parameter: a fixture whose keys are all its own (pieces, work,
   glue, snap) gets --count, -P, -B, -D and the frame budget's knob through its roles, in the
   session and in the program. */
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
#include "budget.h"
#include "cli.h"
#include "session.h"

#define FIXTURES LAVA_TEST_BUILD_DIR "/tests/fixtures"
#define THEME LAVA_SOURCE_DIR "/themes/astro.cfg"

static char warnings[4096];

static void keep_warning(void *user, const char *message)
{
    (void)user;
    size_t used = strlen(warnings);
    snprintf(warnings + used, sizeof warnings - used, "%s\n", message);
}

/* Opens the fixture as the program would for these command-line words (NULL-terminated);
   returns lava_session_start's status, with the stats of the new lamp in *st. */
static int open_with(const char *const *words, lava_stats *st, char *err, size_t n)
{
    static lava_options opt;
    char *argv[32] = {"lavalamp"};
    int argc = 1;
    for (; *words && argc < 31; words++)
        argv[argc++] = (char *)*words;
    assert_int_equal(lava_cli_parse(argc, argv, &opt, err, n), 0);
    lava_session_config config = {
        .backend_dir = FIXTURES, .quality = opt.quality, .sets = opt.sets,
        .set_count = opt.set_count, .count = opt.count, .seed = opt.seed,
        .warn = keep_warning,
    };
    static lava_session s;
    warnings[0] = '\0';
    int status = lava_session_open(&s, &config, THEME, "renamed", err, n);
    if (status == 0) {
        assert_int_equal(lava_session_stats(&s, st), 0);
        lava_session_close(&s);
    }
    return status;
}

static void test_report_flags_set_roles(void **state)
{
    (void)state;
    lava_stats st;
    char err[4096];
    const char *const words[] = {"-B", "2.5", "-D", "1.5", "-P", "7", NULL};
    assert_int_equal(open_with(words, &st, err, sizeof err), 0);
    assert_int_equal(st.blob_count, 7);         /* pieces */
    assert_true(st.mean_speed == 2.5);          /* glue */
    assert_true(st.highest_wax == 1.5);         /* snap */
    assert_int_equal(st.substeps, 8);           /* work, untouched */
    assert_string_equal(warnings, "");
}

static void test_count_is_the_amount_clamped(void **state)
{
    (void)state;
    lava_stats st;
    char err[4096];
    const char *const big[] = {"--count", "99", NULL};
    assert_int_equal(open_with(big, &st, err, sizeof err), 0);
    assert_int_equal(st.blob_count, 40);
    assert_non_null(strstr(warnings, "--count 99: pieces takes 2..40, using 40"));
    /* --set wins over --count, whatever their order. */
    const char *const both[] = {"--set", "pieces=12", "--count", "30", NULL};
    assert_int_equal(open_with(both, &st, err, sizeof err), 0);
    assert_int_equal(st.blob_count, 12);
}

static void test_out_of_range_flag_names_key_and_range(void **state)
{
    (void)state;
    lava_stats st;
    char err[4096];
    const char *const words[] = {"-P", "99", NULL};
    assert_int_equal(open_with(words, &st, err, sizeof err), 2);
    assert_non_null(strstr(err, "-P99: pieces must be a whole number between 2 and 40"));
}

static void test_budget_knob_by_role(void **state)
{
    (void)state;
    lava_session s;
    char err[4096];
    lava_session_config config = {.backend_dir = FIXTURES};
    assert_int_equal(lava_session_open(&s, &config, THEME, "renamed", err, sizeof err), 0);
    int knob = lava_budget_substep_param(s.backend);
    assert_true(knob >= 0);
    assert_string_equal(s.backend->params[knob].key, "work");
    lava_session_close(&s);
}

/* The program's own path: the flags reach the fixture and its stats reach --stats. */
static void test_program_drives_roles(void **state)
{
    (void)state;
    char png[] = "/tmp/lavalamp-roles-XXXXXX.png", csv[] = "/tmp/lavalamp-roles-XXXXXX.csv";
    int fd = mkstemps(png, 4);
    assert_true(fd >= 0);
    close(fd);
    fd = mkstemps(csv, 4);
    assert_true(fd >= 0);
    close(fd);
    char *argv[] = {"lavalamp", "--headless", "--theme", THEME, "--backend", "renamed",
                    "--backend-dir", FIXTURES, "--count", "5", "-B", "3", "-D", "2.5",
                    "--frames", "31", "--size", "64x96", "--output", png, "--stats", csv, NULL};
    assert_int_equal(lava_app_main((int)(sizeof argv / sizeof argv[0]) - 1, argv), 0);
    FILE *f = fopen(csv, "r");
    assert_non_null(f);
    char header[512], line[512];
    assert_non_null(fgets(header, sizeof header, f));
    assert_non_null(fgets(line, sizeof line, f));
    fclose(f);
    unlink(png);
    unlink(csv);
    /* time,blobs,splits,merges,collisions,wax_centre_height,pool_fraction,highest_wax,
       mean_speed,...,substeps */
    double t, centre, pool, highest, speed;
    unsigned blobs;
    unsigned long long splits, merges, collisions;
    assert_int_equal(sscanf(line, "%lf,%u,%llu,%llu,%llu,%lf,%lf,%lf,%lf", &t, &blobs, &splits,
                            &merges, &collisions, &centre, &pool, &highest, &speed), 9);
    assert_int_equal(blobs, 5);
    assert_true(highest == 2.5);
    assert_true(speed == 3.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_report_flags_set_roles),
        cmocka_unit_test(test_count_is_the_amount_clamped),
        cmocka_unit_test(test_out_of_range_flag_names_key_and_range),
        cmocka_unit_test(test_budget_knob_by_role),
        cmocka_unit_test(test_program_drives_roles),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
