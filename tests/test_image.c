/* Tests for PNG stills: pixel-exact round trip with the top row first, clear errors for bad
   directories, and no temporary file left behind whether writing succeeds or fails. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <dirent.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "image.h"

typedef struct fixture {
    char dir[64];
} fixture;

static int setup(void **state)
{
    fixture *f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    snprintf(f->dir, sizeof f->dir, "/tmp/lava-test-image-XXXXXX");
    if (!mkdtemp(f->dir)) {
        free(f);
        return -1;
    }
    *state = f;
    return 0;
}

/* Removes the fixture directory one level deep (the tests make nothing deeper). */
static int teardown(void **state)
{
    fixture *f = *state;
    DIR *d = opendir(f->dir);
    if (d) {
        struct dirent *e;
        while ((e = readdir(d)) != NULL) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, ".."))
                continue;
            char p[512];
            snprintf(p, sizeof p, "%s/%s", f->dir, e->d_name);
            chmod(p, 0700);
            if (remove(p) != 0)
                rmdir(p);
        }
        closedir(d);
    }
    rmdir(f->dir);
    free(f);
    return 0;
}

/* Number of entries in dir whose name contains needle. */
static int count_entries(const char *dir, const char *needle)
{
    DIR *d = opendir(dir);
    int n = 0;
    if (!d)
        return -1;
    struct dirent *e;
    while ((e = readdir(d)) != NULL)
        if (strstr(e->d_name, needle))
            n++;
    closedir(d);
    return n;
}

static void fill_pattern(unsigned char *rgb, int w, int h)
{
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            unsigned char *p = rgb + ((size_t)y * w + x) * 3;
            p[0] = (unsigned char)(x * 7);
            p[1] = (unsigned char)(y * 11);
            p[2] = (unsigned char)(x ^ y);
        }
}

static void test_round_trip(void **state)
{
    fixture *f = *state;
    const int w = 37, h = 23;
    unsigned char rgb[37 * 23 * 3];
    fill_pattern(rgb, w, h);
    rgb[0] = 255; rgb[1] = 0; rgb[2] = 0; /* a red top-left pixel marks the top row */
    char path[128], err[256] = "";
    snprintf(path, sizeof path, "%s/out.png", f->dir);
    assert_int_equal(lava_image_write_png(path, rgb, w, h, err, sizeof err), 0);

    unsigned char *back = NULL;
    int bw = 0, bh = 0;
    assert_int_equal(lava_image_read_png(path, &back, &bw, &bh, err, sizeof err), 0);
    assert_int_equal(bw, w);
    assert_int_equal(bh, h);
    assert_memory_equal(back, rgb, sizeof rgb);
    assert_int_equal(back[0], 255);
    free(back);
    assert_int_equal(count_entries(f->dir, ".tmp"), 0);

    /* Overwriting an existing image replaces it whole. */
    fill_pattern(rgb, 5, 4);
    assert_int_equal(lava_image_write_png(path, rgb, 5, 4, err, sizeof err), 0);
    assert_int_equal(lava_image_read_png(path, &back, &bw, &bh, err, sizeof err), 0);
    assert_int_equal(bw, 5);
    assert_int_equal(bh, 4);
    assert_memory_equal(back, rgb, 5 * 4 * 3);
    free(back);
    assert_int_equal(count_entries(f->dir, ".tmp"), 0);

    /* The mode follows the umask, not mkstemp's private 0600. */
    mode_t old = umask(022);
    assert_int_equal(lava_image_write_png(path, rgb, 5, 4, err, sizeof err), 0);
    umask(old);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_int_equal(st.st_mode & 0777, 0644);
}

static void test_missing_directory(void **state)
{
    fixture *f = *state;
    unsigned char rgb[4 * 4 * 3] = { 0 };
    char path[160], err[512] = "";
    snprintf(path, sizeof path, "%s/no-such-dir/out.png", f->dir);
    assert_int_equal(lava_image_write_png(path, rgb, 4, 4, err, sizeof err), -1);
    assert_non_null(strstr(err, "does not exist"));
    assert_non_null(strstr(err, "no-such-dir"));
}

static void test_parent_is_a_file(void **state)
{
    fixture *f = *state;
    unsigned char rgb[4 * 4 * 3] = { 0 };
    char file[128], path[160], err[512] = "";
    snprintf(file, sizeof file, "%s/plain", f->dir);
    FILE *fp = fopen(file, "w");
    assert_non_null(fp);
    fclose(fp);
    snprintf(path, sizeof path, "%s/out.png", file);
    assert_int_equal(lava_image_write_png(path, rgb, 4, 4, err, sizeof err), -1);
    assert_non_null(strstr(err, "not a directory"));
}

static void test_unwritable_directory(void **state)
{
    fixture *f = *state;
    if (geteuid() == 0) {
        /* Root writes anywhere: permissions cannot be tested. */
        skip();
    }
    unsigned char rgb[4 * 4 * 3] = { 0 };
    char dir[128], path[160], err[512] = "";
    snprintf(dir, sizeof dir, "%s/locked", f->dir);
    assert_int_equal(mkdir(dir, 0500), 0);
    snprintf(path, sizeof path, "%s/out.png", dir);
    assert_int_equal(lava_image_write_png(path, rgb, 4, 4, err, sizeof err), -1);
    assert_non_null(strstr(err, "not writable"));
    assert_int_equal(count_entries(dir, ".tmp"), 0);
}

static void test_failed_rename_leaves_nothing(void **state)
{
    fixture *f = *state;
    unsigned char rgb[4 * 4 * 3] = { 0 };
    char path[128], err[512] = "";
    /* A directory already has the image's name: the write succeeds, the rename cannot. */
    snprintf(path, sizeof path, "%s/taken.png", f->dir);
    assert_int_equal(mkdir(path, 0700), 0);
    assert_int_equal(lava_image_write_png(path, rgb, 4, 4, err, sizeof err), -1);
    assert_true(strlen(err) > 0);
    assert_int_equal(count_entries(f->dir, ".tmp"), 0);
    struct stat st;
    assert_int_equal(stat(path, &st), 0);
    assert_true(S_ISDIR(st.st_mode));
}

static void test_bad_arguments(void **state)
{
    fixture *f = *state;
    unsigned char rgb[3] = { 1, 2, 3 };
    char path[128], err[256];
    snprintf(path, sizeof path, "%s/x.png", f->dir);
    err[0] = '\0';
    assert_int_equal(lava_image_write_png(path, rgb, 0, 1, err, sizeof err), -1);
    assert_non_null(strstr(err, "size"));
    assert_int_equal(lava_image_write_png(path, NULL, 1, 1, err, sizeof err), -1);
    assert_int_equal(lava_image_write_png(NULL, rgb, 1, 1, err, sizeof err), -1);
    assert_int_equal(lava_image_write_png("", rgb, 1, 1, NULL, 0), -1);
    assert_int_equal(count_entries(f->dir, "x.png"), 0);

    /* Reading something that is not a PNG, or nothing at all. */
    char text[128];
    snprintf(text, sizeof text, "%s/text.png", f->dir);
    FILE *fp = fopen(text, "w");
    assert_non_null(fp);
    fputs("definitely not a png file", fp);
    fclose(fp);
    unsigned char *back = (unsigned char *)1;
    int w = 7, h = 7;
    assert_int_equal(lava_image_read_png(text, &back, &w, &h, err, sizeof err), -1);
    assert_null(back);
    assert_non_null(strstr(err, "not a PNG"));
    assert_int_equal(lava_image_read_png("/nonexistent/x.png", &back, &w, &h, err, sizeof err),
                     -1);
    assert_non_null(strstr(err, "/nonexistent/x.png"));

    /* A truncated PNG is refused, not read past its end. */
    char good[128];
    snprintf(good, sizeof good, "%s/good.png", f->dir);
    unsigned char img[16 * 16 * 3];
    fill_pattern(img, 16, 16);
    assert_int_equal(lava_image_write_png(good, img, 16, 16, err, sizeof err), 0);
    assert_int_equal(truncate(good, 60), 0);
    assert_int_equal(lava_image_read_png(good, &back, &w, &h, err, sizeof err), -1);
    assert_null(back);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_round_trip, setup, teardown),
        cmocka_unit_test_setup_teardown(test_missing_directory, setup, teardown),
        cmocka_unit_test_setup_teardown(test_parent_is_a_file, setup, teardown),
        cmocka_unit_test_setup_teardown(test_unwritable_directory, setup, teardown),
        cmocka_unit_test_setup_teardown(test_failed_rename_leaves_nothing, setup, teardown),
        cmocka_unit_test_setup_teardown(test_bad_arguments, setup, teardown),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
