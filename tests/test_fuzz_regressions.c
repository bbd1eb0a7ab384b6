/* Replays every fuzz regression, committed corpus file and hand-written seed through the same
   entry points the libFuzzer targets use (tests/fuzz/fuzz.h), built here with gcc. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "fuzz/fuzz.h"
#include "cli.h"
#include "theme.h"

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define SRC LAVA_SOURCE_DIR

typedef int fuzz_entry(const uint8_t *data, size_t size);

static uint8_t *read_all(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        return NULL;
    size_t cap = 4096, n = 0;
    uint8_t *buf = malloc(cap);
    for (;;) {
        if (!buf)
            break;
        n += fread(buf + n, 1, cap - n, f);
        if (n < cap)
            break;
        uint8_t *grown = realloc(buf, cap * 2);
        if (!grown) {
            free(buf);
            buf = NULL;
            break;
        }
        buf = grown;
        cap *= 2;
    }
    fclose(f);
    *size = n;
    return buf;
}

/* Feeds every regular file in dir (missing: none) to entry; fails naming the first file
   that breaks an invariant. Returns the number of files fed. */
static int replay_dir(fuzz_entry *entry, const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return 0;
    int fed = 0;
    struct dirent *de;
    while ((de = readdir(d)) != NULL) {
        if (de->d_name[0] == '.')
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", dir, de->d_name);
        size_t size = 0;
        uint8_t *data = read_all(path, &size);
        if (!data)
            continue;  /* a subdirectory */
        int rc = entry(data, size);
        free(data);
        if (rc != 0) {
            closedir(d);
            fail_msg("%s: broke a fuzz invariant (see the message above)", path);
        }
        fed++;
    }
    closedir(d);
    return fed;
}

static void replay_theme_inputs(void **state)
{
    (void)state;
    int regressions = replay_dir(lava_fuzz_theme, SRC "/tests/fuzz/regressions/theme");
    int others = replay_dir(lava_fuzz_theme, SRC "/tests/fuzz/corpus/theme") +
                 replay_dir(lava_fuzz_theme, SRC "/tests/fuzz/seeds/theme") +
                 replay_dir(lava_fuzz_theme, SRC "/themes") +
                 replay_dir(lava_fuzz_theme, SRC "/tests/data/themes");
    print_message("theme: %d regression files, %d corpus, seed and example files\n",
                  regressions, others);
    assert_true(others >= 20);   /* the corpus has not gone missing */
}

static void replay_cli_inputs(void **state)
{
    (void)state;
    int regressions = replay_dir(lava_fuzz_cli, SRC "/tests/fuzz/regressions/cli");
    int others = replay_dir(lava_fuzz_cli, SRC "/tests/fuzz/corpus/cli") +
                 replay_dir(lava_fuzz_cli, SRC "/tests/fuzz/seeds/cli");
    print_message("cli: %d regression files, %d corpus and seed files\n", regressions, others);
    assert_true(others >= 10);
}

/* The harness on inputs whose outcome is known: a good theme, and an @include that the
   loader refuses itself (the harness's fopen guard is the second line of defence). */
static void theme_harness_known_inputs(void **state)
{
    (void)state;
    const char *good = "name = \"m\";\nbottle = { height = 20.0; radius = [ 4.0 ]; };\n";
    assert_int_equal(lava_fuzz_theme((const uint8_t *)good, strlen(good)), 0);
    const char *include = "name = \"m\";\n@include \"/etc/passwd\"\n";
    assert_int_equal(lava_fuzz_theme((const uint8_t *)include, strlen(include)), 0);
    lava_theme t;
    char err[256];
    assert_int_equal(lava_theme_load_string(include, "x.cfg", &t, err, sizeof err, NULL, NULL),
                     -1);
    assert_non_null(strstr(err, "x.cfg:2: @include is not allowed"));
}

static void cli_harness_splits_lines(void **state)
{
    (void)state;
    const char *args = "--headless\n--size\n160x240\n--output\nx%05d.png\n";
    assert_int_equal(lava_fuzz_cli((const uint8_t *)args, strlen(args)), 0);
    assert_int_equal(lava_fuzz_cli((const uint8_t *)"", 0), 0);
    const char *nul = "--theme\nast\0ro";
    assert_int_equal(lava_fuzz_cli((const uint8_t *)nul, 14), 0);
}

/* Found by fuzz_cli (tests/fuzz/regressions/cli/output-width-overflow): the N of a %0Nd
   overflowed an int in lava_cli_output_name on a long run of digits, and a width over 20
   passed the parser only to fail when the first frame was written. */
static void cli_output_width_regression(void **state)
{
    (void)state;
    char name[64];
    assert_int_equal(lava_cli_output_conversions("x%020d.png"), 1);
    assert_int_equal(lava_cli_output_name("x%020d.png", 5, name, sizeof name), 0);
    assert_string_equal(name, "x00000000000000000005.png");
    assert_int_equal(lava_cli_output_conversions("x%021d.png"), -1);
    assert_int_equal(lava_cli_output_conversions("x%073709550737095516d.png"), -1);
    assert_int_equal(lava_cli_output_name("x%073709550737095516d.png", 5, name, sizeof name),
                     -1);
    static lava_options opt;
    char err[256];
    char program[] = "lavalamp", output[] = "--output", pattern[] = "x%025d.png";
    char *argv[] = { program, output, pattern, NULL };
    assert_int_equal(lava_cli_parse(3, argv, &opt, err, sizeof err), -1);
    assert_non_null(strstr(err, "N up to 20"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(replay_theme_inputs),
        cmocka_unit_test(replay_cli_inputs),
        cmocka_unit_test(theme_harness_known_inputs),
        cmocka_unit_test(cli_harness_splits_lines),
        cmocka_unit_test(cli_output_width_regression),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
