/* Plugin loader: good, missing-symbol, wrong-ABI and hook-less fixtures, permission checks,
   and the directory search with its messages. */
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

#include "params.h"
#include "plugin.h"

#define FIXTURES LAVA_TEST_BUILD_DIR "/tests/fixtures"

static void expect_refused(const char *path, const char *needle1, const char *needle2)
{
    lava_plugin p;
    char err[8192];
    assert_int_equal(lava_plugin_open(path, &p, err, sizeof err), -1);
    assert_null(p.handle);
    if (!strstr(err, needle1) || (needle2 && !strstr(err, needle2)))
        fail_msg("message '%s' lacks '%s'/'%s'", err, needle1, needle2 ? needle2 : "");
}

static void test_good(void **state)
{
    (void)state;
    lava_plugin p;
    char err[8192];
    assert_int_equal(lava_plugin_open(FIXTURES "/good.so", &p, err, sizeof err), 0);
    assert_string_equal(p.backend.name, "good");
    assert_int_equal(p.backend.param_count, 3);
    assert_string_equal(p.backend.params[0].key, "balls");
    assert_non_null(p.backend.get_stats);
    assert_string_equal(p.path, FIXTURES "/good.so");
    lava_plugin_close(&p);
    assert_null(p.handle);
}

static void test_refusals(void **state)
{
    (void)state;
    expect_refused("build/tests/fixtures/good.so", "absolute paths only", NULL);
    expect_refused(FIXTURES "/missing_symbol.so", FIXTURES "/missing_symbol.so",
                   "no 'lava_backend_entry' symbol");
    char speaks[64];
    snprintf(speaks, sizeof speaks, "speaks ABI %d.%d", LAVA_ABI_MAJOR, LAVA_ABI_MINOR);
    expect_refused(FIXTURES "/wrong_abi.so", "built for ABI 99.3", speaks);
    expect_refused(FIXTURES "/broken_hooks.so", "has no create", NULL);
    expect_refused(FIXTURES "/bad_default.so", "its default quality 'high' is not one of its "
                   "levels", NULL);
    expect_refused(FIXTURES "/bad_roles.so", "its amount of wax role names 'pieces', which is "
                   "no parameter", NULL);
    expect_refused(FIXTURES "/does_not_exist.so", "No such file", NULL);
    expect_refused(FIXTURES, "not a regular file", NULL);
}

/* An ABI 1.2 plugin loads on this host, and nothing past its descriptor is read: its default
   level is the fallback, medium, not what lies beyond its struct_size. */
static void test_older_minor(void **state)
{
    (void)state;
    lava_plugin p;
    char err[8192];
    assert_int_equal(lava_plugin_open(FIXTURES "/abi12.so", &p, err, sizeof err), 0);
    assert_int_equal(p.backend.abi_minor, 2);
    assert_int_equal(p.backend.preset_count, 2);
    assert_null(p.backend.default_quality);
    assert_int_equal(lava_params_default_quality(&p.backend), LAVA_QUALITY_MEDIUM);
    lava_plugin_close(&p);
}

static void copy_file(const char *from, const char *to)
{
    FILE *in = fopen(from, "rb"), *out = fopen(to, "wb");
    assert_non_null(in);
    assert_non_null(out);
    char buf[65536];
    size_t n;
    while ((n = fread(buf, 1, sizeof buf, in)) > 0)
        assert_int_equal(fwrite(buf, 1, n, out), n);
    fclose(in);
    fclose(out);
}

static void test_permissions(void **state)
{
    (void)state;
    char dir[] = "/tmp/lavalamp-plugin-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256];
    snprintf(path, sizeof path, "%s/good.so", dir);
    copy_file(FIXTURES "/good.so", path);

    assert_int_equal(chmod(path, 0644), 0);
    assert_int_equal(chmod(dir, 0775), 0);
    expect_refused(path, "is writable by group or others", "0775");

    assert_int_equal(chmod(dir, 0755), 0);
    assert_int_equal(chmod(path, 0666), 0);
    expect_refused(path, "file is writable by group or others", "0666");

    assert_int_equal(chmod(path, 0644), 0);
    lava_plugin p;
    char err[8192];
    assert_int_equal(lava_plugin_open(path, &p, err, sizeof err), 0);
    lava_plugin_close(&p);
    unlink(path);
    rmdir(dir);
}

/* The checks follow a link to the file it names: a backend in a directory anyone may write
   is refused however it is reached; and a directory above the file is checked too. */
static void test_links_and_ancestors(void **state)
{
    (void)state;
    char top[] = "/tmp/lavalamp-plugin-XXXXXX";
    assert_non_null(mkdtemp(top));
    char open_dir[64], safe_dir[64], planted[128], link[128], deep[128], deep_dir[96];
    snprintf(open_dir, sizeof open_dir, "%s/open", top);
    snprintf(safe_dir, sizeof safe_dir, "%s/safe", top);
    assert_int_equal(mkdir(open_dir, 0755), 0);
    assert_int_equal(chmod(open_dir, 0777), 0);
    assert_int_equal(mkdir(safe_dir, 0755), 0);
    snprintf(planted, sizeof planted, "%s/good.so", open_dir);
    copy_file(FIXTURES "/good.so", planted);
    assert_int_equal(chmod(planted, 0644), 0);
    snprintf(link, sizeof link, "%s/good.so", safe_dir);
    assert_int_equal(symlink(planted, link), 0);
    expect_refused(link, "the directory", "is writable by group or others (mode 0777)");

    /* open/safe2/good.so: its own directory is fine, the one above it is not. */
    snprintf(deep_dir, sizeof deep_dir, "%s/inner", open_dir);
    assert_int_equal(mkdir(deep_dir, 0755), 0);
    snprintf(deep, sizeof deep, "%s/good.so", deep_dir);
    copy_file(FIXTURES "/good.so", deep);
    assert_int_equal(chmod(deep, 0644), 0);
    expect_refused(deep, open_dir, "0777");
    /* Sticky, as /tmp is: others may add entries but not move ours. */
    assert_int_equal(chmod(open_dir, 01777), 0);
    lava_plugin p;
    char err[8192];
    if (lava_plugin_open(deep, &p, err, sizeof err) != 0)
        fail_msg("under a sticky directory: %s", err);
    lava_plugin_close(&p);

    unlink(deep);
    rmdir(deep_dir);
    unlink(link);
    unlink(planted);
    rmdir(open_dir);
    rmdir(safe_dir);
    rmdir(top);
}

/* As root, a backend that another user owns (or sits in their directory) is not run. */
static void test_ownership(void **state)
{
    (void)state;
    if (geteuid() != 0)
        skip();
    char dir[] = "/tmp/lavalamp-plugin-XXXXXX";
    assert_non_null(mkdtemp(dir));
    char path[256];
    snprintf(path, sizeof path, "%s/good.so", dir);
    copy_file(FIXTURES "/good.so", path);
    assert_int_equal(chmod(path, 0755), 0);
    assert_int_equal(chmod(dir, 0755), 0);
    assert_int_equal(chown(path, 65534, 65534), 0);
    expect_refused(path, "the file is owned by uid 65534, neither root nor you", NULL);
    assert_int_equal(chown(path, 0, 0), 0);
    assert_int_equal(chown(dir, 65534, 65534), 0);
    expect_refused(path, "is owned by uid 65534, neither root nor you", dir);
    unlink(path);
    rmdir(dir);
}

static void test_find(void **state)
{
    (void)state;
    setenv("LAVALAMP_BACKEND_PATH", "/nonexistent/lavalamp:" FIXTURES, 1);
    lava_plugin p;
    char err[8192];
    assert_int_equal(lava_plugin_find("good", NULL, &p, err, sizeof err), 0);
    assert_string_equal(p.path, FIXTURES "/good.so");
    lava_plugin_close(&p);

    assert_int_equal(lava_plugin_find("nope", NULL, &p, err, sizeof err), -1);
    assert_non_null(strstr(err, "backend 'nope' not found"));
    assert_non_null(strstr(err, "/nonexistent/lavalamp/nope.so (absent)"));
    assert_non_null(strstr(err, FIXTURES "/nope.so (absent)"));

    assert_int_equal(lava_plugin_find("wrong_abi", NULL, &p, err, sizeof err), -1);
    assert_non_null(strstr(err, "built for ABI 99.3"));

    assert_int_equal(lava_plugin_find("../good", NULL, &p, err, sizeof err), -1);
    assert_non_null(strstr(err, "only letters"));

    /* --backend-dir is searched first, even when the environment names other places. */
    setenv("LAVALAMP_BACKEND_PATH", "/nonexistent/lavalamp", 1);
    assert_int_equal(lava_plugin_find("good", FIXTURES, &p, err, sizeof err), 0);
    lava_plugin_close(&p);
    unsetenv("LAVALAMP_BACKEND_PATH");
}

struct listing { int good; int refused_abi; };

static void on_plugin(void *user, const lava_plugin *p)
{
    struct listing *l = user;
    if (strcmp(p->backend.name, "good") == 0)
        l->good++;
}

static void on_refused(void *user, const char *message)
{
    struct listing *l = user;
    if (strstr(message, "ABI 99.3"))
        l->refused_abi++;
}

static void test_list(void **state)
{
    (void)state;
    struct listing l = {0, 0};
    int n = lava_plugin_list(FIXTURES, on_plugin, on_refused, &l);
    assert_true(n >= 1);
    assert_int_equal(l.good, 1);
    assert_int_equal(l.refused_abi, 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_good),
        cmocka_unit_test(test_refusals),
        cmocka_unit_test(test_older_minor),
        cmocka_unit_test(test_permissions),
        cmocka_unit_test(test_links_and_ancestors),
        cmocka_unit_test(test_ownership),
        cmocka_unit_test(test_find),
        cmocka_unit_test(test_list),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
