/* For the C tests that work on files: `dir`, a private directory made before each test and
   removed after it (cmocka's setup and teardown), and write_text. Included once, after
   cmocka.h, with TEMPDIR_NAME (a word for the directory's name) defined. */
#ifndef LAVA_TEST_TEMPDIR_H
#define LAVA_TEST_TEMPDIR_H

#include <stdio.h>
#include <stdlib.h>

static char dir[64];   /* "/tmp/lavalamp-NAME-XXXXXX" */

static int setup(void **state)
{
    (void)state;
    snprintf(dir, sizeof dir, "/tmp/lavalamp-" TEMPDIR_NAME "-XXXXXX");
    return mkdtemp(dir) ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    char cmd[512];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* Writes text to path, as a user's file. */
static inline void write_text(const char *path, const char *text)
{
    FILE *f = fopen(path, "w");
    assert_non_null(f);
    fputs(text, f);
    assert_int_equal(fclose(f), 0);
}

#endif
