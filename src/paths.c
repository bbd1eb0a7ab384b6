/* Search directories for themes, backends and video modules. The build and source trees are
   searched only when the running program is the one the build produced. */
#include "paths.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef LAVA_LIBDIR
#define LAVA_LIBDIR "/usr/local/lib/lavalamp"
#endif
#ifndef LAVA_DATADIR
#define LAVA_DATADIR "/usr/local/share/lavalamp"
#endif
#ifndef LAVA_BINDIR
#define LAVA_BINDIR "/usr/local/bin"
#endif
#ifndef LAVA_LIBEXECDIR
#define LAVA_LIBEXECDIR "/usr/local/libexec"
#endif

void lava_paths_add(lava_path_list *list, const char *dir)
{
    if (!dir || dir[0] != '/' || list->count >= LAVA_PATHS_MAX)
        return;
    size_t n = strlen(dir);
    while (n > 1 && dir[n - 1] == '/')
        n--;
    if (n >= LAVA_PATH_MAX || n >= sizeof list->text - list->used)
        return;
    for (int i = 0; i < list->count; i++)
        if (strlen(list->dirs[i]) == n && strncmp(list->dirs[i], dir, n) == 0)
            return;
    char *copy = list->text + list->used;
    memcpy(copy, dir, n);
    copy[n] = '\0';
    list->used += n + 1;
    list->dirs[list->count++] = copy;
}

static void add_joined(lava_path_list *list, const char *a, const char *b)
{
    char buf[4096];
    int n = snprintf(buf, sizeof buf, "%s%s", a, b);
    if (n > 0 && (size_t)n < sizeof buf)
        lava_paths_add(list, buf);
}

/* Adds each absolute entry of a colon-separated list, each followed by suffix. */
static void add_each(lava_path_list *list, const char *colon_list, const char *suffix)
{
    if (!colon_list)
        return;
    const char *p = colon_list;
    while (*p) {
        const char *end = strchr(p, ':');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        char dir[4096];
        if (n > 0 && n < sizeof dir) {
            memcpy(dir, p, n);
            dir[n] = '\0';
            add_joined(list, dir, suffix);
        }
        if (!end)
            break;
        p = end + 1;
    }
}

const char *lava_paths_first_relative(const char *colon_list, char *entry, size_t size)
{
    for (const char *p = colon_list; p && *p;) {
        const char *end = strchr(p, ':');
        size_t n = end ? (size_t)(end - p) : strlen(p);
        if (n > 0 && p[0] != '/') {
            snprintf(entry, size, "%.*s", (int)n, p);
            return entry;
        }
        if (!end)
            break;
        p = end + 1;
    }
    return NULL;
}

/* Directory of the running program, or "" if unknown. */
static const char *exe_dir(void)
{
    static char dir[PATH_MAX];
    static int done;
    if (done)
        return dir;
    done = 1;
    ssize_t n = readlink("/proc/self/exe", dir, sizeof dir - 1);
    if (n <= 0) {
        dir[0] = '\0';
        return dir;
    }
    dir[n] = '\0';
    char *slash = strrchr(dir, '/');
    if (slash)
        *slash = '\0';
    return dir;
}

/* Where the installed tree is rooted: "" for a real install, $DESTDIR for a staged one (the
   program in $DESTDIR$(bindir) or $DESTDIR$(libexecdir)/xscreensaver finds its files under
   $DESTDIR), NULL when the program is not in an installed place at all. */
static const char *install_root(void)
{
    static char root[PATH_MAX];
    static const char *cached;
    static int done;
    if (done)
        return cached;
    done = 1;
    const char *dir = exe_dir();
    const char *homes[] = {LAVA_BINDIR, LAVA_LIBEXECDIR "/xscreensaver"};
    size_t len = strlen(dir);
    for (size_t i = 0; i < sizeof homes / sizeof homes[0]; i++) {
        size_t hl = strlen(homes[i]);
        if (len >= hl && strcmp(dir + len - hl, homes[i]) == 0 && len - hl < sizeof root) {
            memcpy(root, dir, len - hl);
            root[len - hl] = '\0';
            cached = root;
            break;
        }
    }
    return cached;
}

/* Adds an installed directory: under the staging root when there is one, as compiled in
   otherwise (a program run from elsewhere still finds a real install). */
static void add_installed(lava_path_list *list, const char *dir, const char *suffix)
{
    const char *root = install_root();
    char buf[4096];
    snprintf(buf, sizeof buf, "%s%s", root ? root : "", dir);
    add_joined(list, buf, suffix);
}

/* The build tree: the directory of a program the build made holds LAVA_BUILD_TREE_MARK
   (tests and the benchmark run one level down, in tests/ and bench/), whose one line is the
   source tree's path. Found at run time, so no path of the build is compiled in and two
   builds of one source give the same program. Sets build (the build tree) and source. */
static int find_build_tree(const char **build, const char **source)
{
    static char build_dir[PATH_MAX], source_dir[PATH_MAX];
    static int found = -1;
    if (found < 0) {
        found = 0;
        const char *dir = exe_dir();
        size_t len = strlen(dir);
        snprintf(build_dir, sizeof build_dir, "%s", dir);
        if ((len > 6 && strcmp(dir + len - 6, "/tests") == 0) ||
            (len > 6 && strcmp(dir + len - 6, "/bench") == 0))
            build_dir[len - 6] = '\0';
        char mark[PATH_MAX + 64];
        snprintf(mark, sizeof mark, "%s/" LAVA_BUILD_TREE_MARK, build_dir);
        FILE *f = dir[0] ? fopen(mark, "r") : NULL;
        if (f) {
            if (fgets(source_dir, sizeof source_dir, f) && source_dir[0] == '/') {
                source_dir[strcspn(source_dir, "\n")] = '\0';
                found = 1;
            }
            fclose(f);
        }
    }
    *build = build_dir;
    *source = source_dir;
    return found;
}

int lava_paths_in_build_tree(void)
{
    const char *build, *source;
    return find_build_tree(&build, &source);
}

void lava_paths_themes(lava_path_list *list)
{
    list->count = 0;
    list->used = 0;
    const char *config = getenv("XDG_CONFIG_HOME");
    const char *home = getenv("HOME");
    if (config && config[0] == '/')
        add_joined(list, config, "/lavalamp/themes");
    else if (home && home[0] == '/')
        add_joined(list, home, "/.config/lavalamp/themes");
    const char *data_dirs = getenv("XDG_DATA_DIRS");
    if (!data_dirs || !data_dirs[0])
        data_dirs = "/usr/local/share:/usr/share";
    add_each(list, data_dirs, "/lavalamp/themes");
    add_installed(list, LAVA_DATADIR, "/themes");
    const char *build, *source;
    if (find_build_tree(&build, &source))
        add_joined(list, source, "/themes");
}

void lava_paths_backends(lava_path_list *list, const char *extra)
{
    list->count = 0;
    list->used = 0;
    if (extra)
        lava_paths_add(list, extra);
    add_each(list, getenv("LAVALAMP_BACKEND_PATH"), "");
    add_installed(list, LAVA_LIBDIR, "/backends");
    const char *build, *source;
    if (find_build_tree(&build, &source))
        add_joined(list, build, "/backends");
}

void lava_paths_video(lava_path_list *list)
{
    list->count = 0;
    list->used = 0;
    /* The build tree first: a developer's fresh modules must win over an older install. */
    const char *build, *source;
    if (find_build_tree(&build, &source))
        add_joined(list, build, "/video");
    add_installed(list, LAVA_LIBDIR, "/video");
}
