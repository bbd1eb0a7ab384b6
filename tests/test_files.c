/* The user's files: what is read must be a regular file and is opened without blocking;
   what is replaced goes through a temporary file, keeps its mode, is not replaced when
   read-only, and is reached through a link only when the link is the user's (or root's);
   the --stats log refuses the same; temporary files a killed run left are cleaned. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include "files.h"

#define TEMPDIR_NAME "files"
#include "support/tempdir.h"

static void in_dir(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", dir, name);
}

static void expect_message(int rc, const char *err, const char *needle)
{
    assert_int_equal(rc, -1);
    if (!strstr(err, needle))
        fail_msg("message '%s' lacks '%s'", err, needle);
}

/* A file written through lava_file_out: 0 or -1 with err. */
static int replace_with(const char *path, const char *text, char *err, size_t n)
{
    lava_file_out out;
    if (lava_file_out_begin(&out, path, 0, err, n) != 0)
        return -1;
    fputs(text, out.f);
    return lava_file_out_commit(&out, err, n);
}

static void read_back(const char *path, char *buf, size_t size)
{
    FILE *f = fopen(path, "r");
    assert_non_null(f);
    size_t n = fread(buf, 1, size - 1, f);
    buf[n] = '\0';
    fclose(f);
}

/* A FIFO would block open() until a writer came, deaf to SIGTERM: refused at once. */
static void test_read_refuses_what_is_not_a_file(void **state)
{
    (void)state;
    char path[128], err[512], *text;
    size_t len;
    in_dir(path, sizeof path, "fifo.cfg");
    assert_int_equal(mkfifo(path, 0600), 0);
    expect_message(lava_file_read(path, 1024, "a theme", &text, &len, err, sizeof err), err,
                   "fifo.cfg: not a regular file");
    assert_null(text);
    expect_message(lava_file_read(dir, 1024, "a theme", &text, &len, err, sizeof err), err,
                   "cannot read: Is a directory");
    in_dir(path, sizeof path, "missing.cfg");
    assert_int_equal(lava_file_read(path, 1024, "a theme", &text, &len, err, sizeof err), -1);
    assert_int_equal(errno, ENOENT);

    in_dir(path, sizeof path, "big.cfg");
    write_text(path, "0123456789");
    expect_message(lava_file_read(path, 9, "a theme", &text, &len, err, sizeof err), err,
                   "too large for a theme (at most 9 bytes)");
    assert_int_equal(lava_file_read(path, 10, "a theme", &text, &len, err, sizeof err), 0);
    assert_int_equal(len, 10);
    assert_string_equal(text, "0123456789");
    free(text);
}

/* Read-only is the owner's "do not replace"; an existing file keeps its mode. */
static void test_replace_respects_the_file(void **state)
{
    (void)state;
    char path[128], err[512], buf[64];
    in_dir(path, sizeof path, "frame.png");
    write_text(path, "old");
    assert_int_equal(chmod(path, 0444), 0);
    expect_message(replace_with(path, "new", err, sizeof err), err,
                   "is read-only (mode 0444); not replaced");
    read_back(path, buf, sizeof buf);
    assert_string_equal(buf, "old");

    assert_int_equal(chmod(path, 0640), 0);
    assert_int_equal(replace_with(path, "new", err, sizeof err), 0);
    read_back(path, buf, sizeof buf);
    assert_string_equal(buf, "new");
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 07777, 0640);
}

/* The user's own link is written through (the link stays a link); another user's is not
   followed (as root, whose write could land anywhere). */
static void test_replace_through_links(void **state)
{
    (void)state;
    char target[128], link[128], err[512], buf[64];
    in_dir(target, sizeof target, "real.png");
    in_dir(link, sizeof link, "link.png");
    write_text(target, "old");
    assert_int_equal(symlink(target, link), 0);
    assert_int_equal(replace_with(link, "new", err, sizeof err), 0);
    struct stat st;
    assert_int_equal(lstat(link, &st), 0);
    assert_true(S_ISLNK(st.st_mode));
    read_back(target, buf, sizeof buf);
    assert_string_equal(buf, "new");

    if (geteuid() != 0)
        return; /* only root can give a link to someone else */
    assert_int_equal(lchown(link, 65534, 65534), 0);
    expect_message(replace_with(link, "evil", err, sizeof err), err,
                   "a symbolic link owned by another user (uid 65534); not followed");
    FILE *log = lava_file_open_log(link, err, sizeof err);
    assert_null(log);
    assert_non_null(strstr(err, "not followed"));
    read_back(target, buf, sizeof buf);
    assert_string_equal(buf, "new");
}

/* Any legal name can be written: the temporary name does not grow with it. */
static void test_replace_long_names(void **state)
{
    (void)state;
    char name[256], path[400], err[512];
    memset(name, 'a', 251);
    snprintf(name + 251, sizeof name - 251, ".png");
    assert_int_equal(strlen(name), 255);
    snprintf(path, sizeof path, "%s/%s", dir, name);
    if (replace_with(path, "x", err, sizeof err) != 0)
        fail_msg("a 255-byte name: %s", err);
    assert_int_equal(access(path, F_OK), 0);
}

static int count_temporaries(void)
{
    DIR *d = opendir(dir);
    assert_non_null(d);
    int n = 0;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        n += strncmp(e->d_name, LAVA_FILE_TMP_PREFIX, strlen(LAVA_FILE_TMP_PREFIX)) == 0;
    closedir(d);
    return n;
}

/* What a SIGKILL left (an hour old) goes with the next write; one being written (fresh)
   stays; the next write in the same process does not scan again. */
static void test_stale_temporaries_cleaned(void **state)
{
    (void)state;
    char old[128], fresh[128], path[128], err[512];
    in_dir(old, sizeof old, LAVA_FILE_TMP_PREFIX "aaaaaa");
    in_dir(fresh, sizeof fresh, LAVA_FILE_TMP_PREFIX "bbbbbb");
    write_text(old, "cut short");
    write_text(fresh, "in flight");
    struct timeval then[2] = {{time(NULL) - LAVA_FILE_STALE_SECONDS - 60, 0},
                              {time(NULL) - LAVA_FILE_STALE_SECONDS - 60, 0}};
    assert_int_equal(utimes(old, then), 0);
    in_dir(path, sizeof path, "clean.png");
    assert_int_equal(replace_with(path, "x", err, sizeof err), 0);
    assert_int_equal(access(old, F_OK), -1);
    assert_int_equal(access(fresh, F_OK), 0);
    assert_int_equal(count_temporaries(), 1);
}

/* --stats: a FIFO or a directory is refused at once; a regular file is emptied. */
static void test_log_refusals(void **state)
{
    (void)state;
    char path[128], err[512], buf[64];
    in_dir(path, sizeof path, "stats.fifo");
    assert_int_equal(mkfifo(path, 0600), 0);
    assert_null(lava_file_open_log(path, err, sizeof err));
    assert_non_null(strstr(err, "not a regular file"));
    assert_null(lava_file_open_log(dir, err, sizeof err));
    assert_non_null(strstr(err, "a directory has that name"));

    in_dir(path, sizeof path, "stats.csv");
    write_text(path, "an old run's lines\n");
    FILE *f = lava_file_open_log(path, err, sizeof err);
    assert_non_null(f);
    fputs("time\n", f);
    assert_int_equal(fclose(f), 0);
    read_back(path, buf, sizeof buf);
    assert_string_equal(buf, "time\n");
    assert_int_equal(lava_file_same(path, path), 1);
    assert_int_equal(lava_file_same(path, dir), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_read_refuses_what_is_not_a_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_replace_respects_the_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_replace_through_links, setup, teardown),
        cmocka_unit_test_setup_teardown(test_replace_long_names, setup, teardown),
        cmocka_unit_test_setup_teardown(test_stale_temporaries_cleaned, setup, teardown),
        cmocka_unit_test_setup_teardown(test_log_refusals, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
