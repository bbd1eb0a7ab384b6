/* Themes found by name or path along the search directories, and listed. */
#include "theme_internal.h"
#include "paths.h"
#include "lavalamp/error.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- Finding ----------------------------------------------------------------------------- */

static int readable_file(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode) && access(path, R_OK) == 0;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcmp(s + n - m, suffix) == 0;
}

int lava_theme_find(const char *name_or_path, char *path, size_t path_size,
                    char *err, size_t err_size)
{
    if (err && err_size)
        err[0] = '\0';
    if (!name_or_path || !name_or_path[0]) {
        lava_fail(err, err_size, "no theme name given");
        return -1;
    }
    if (!path || path_size == 0) {
        lava_fail(err, err_size, "no room for the theme's path");
        return -1;
    }
    if (strchr(name_or_path, '/') || ends_with(name_or_path, ".cfg")) {
        if (strlen(name_or_path) >= path_size) {
            lava_fail(err, err_size, "%s: path too long", name_or_path);
            return -1;
        }
        struct stat st;
        if (stat(name_or_path, &st) != 0 || access(name_or_path, R_OK) != 0) {
            lava_fail(err, err_size, "%s: cannot read: %s", name_or_path, strerror(errno));
            return -1;
        }
        if (S_ISDIR(st.st_mode)) {
            lava_fail(err, err_size, "%s: cannot read: %s", name_or_path, strerror(EISDIR));
            return -1;
        }
        snprintf(path, path_size, "%s", name_or_path);
        return 0;
    }
    lava_path_list dirs;
    lava_paths_themes(&dirs);
    char candidate[4096 + 300];
    for (int i = 0; i < dirs.count; i++) {
        int n = snprintf(candidate, sizeof candidate, "%s/%s.cfg", dirs.dirs[i], name_or_path);
        if (n < 0 || (size_t)n >= sizeof candidate || !readable_file(candidate))
            continue;
        if ((size_t)n >= path_size) {
            lava_fail(err, err_size, "%s: path too long", candidate);
            return -1;
        }
        memcpy(path, candidate, (size_t)n + 1);
        return 0;
    }
    if (err && err_size) {
        int n = snprintf(err, err_size, "theme '%.200s' not found (no %.200s.cfg in", name_or_path,
                         name_or_path);
        for (int i = 0; i < dirs.count && n >= 0 && (size_t)n < err_size; i++)
            n += snprintf(err + n, err_size - (size_t)n, "%s %s", i ? "," : "", dirs.dirs[i]);
        if (dirs.count == 0 && n >= 0 && (size_t)n < err_size)
            n += snprintf(err + n, err_size - (size_t)n, " any directory: none to search");
        if (n >= 0 && (size_t)n < err_size)
            snprintf(err + n, err_size - (size_t)n, ")");
    }
    return -1;
}

typedef struct theme_entry {
    char *name;
    char *path;
    int order;    /* index of the directory it came from: the lowest wins */
} theme_entry;

static int entry_cmp(const void *a, const void *b)
{
    const theme_entry *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    if (c)
        return c;
    return (x->order > y->order) - (x->order < y->order);
}

int lava_theme_list(lava_theme_list_fn *fn, void *user)
{
    lava_path_list dirs;
    lava_paths_themes(&dirs);
    theme_entry *list = NULL;
    size_t count = 0, cap = 0;
    for (int i = 0; i < dirs.count; i++) {
        DIR *d = opendir(dirs.dirs[i]);
        if (!d)
            continue;
        struct dirent *de;
        while ((de = readdir(d)) != NULL) {
            const char *fname = de->d_name;
            /* Hidden files are editor droppings (.#astro.cfg), not themes. */
            if (fname[0] == '.' || !ends_with(fname, ".cfg"))
                continue;
            char full[4096 + 300];
            int n = snprintf(full, sizeof full, "%s/%s", dirs.dirs[i], fname);
            if (n < 0 || (size_t)n >= sizeof full || !readable_file(full))
                continue;
            if (count == cap) {
                size_t ncap = cap ? cap * 2 : 32;
                theme_entry *grown = realloc(list, ncap * sizeof *list);
                if (!grown)
                    break;
                list = grown;
                cap = ncap;
            }
            theme_entry *e = &list[count];
            e->name = strdup(fname);
            e->path = strdup(full);
            e->order = i;
            if (!e->name || !e->path) {
                free(e->name);
                free(e->path);
                continue;
            }
            e->name[strlen(e->name) - 4] = '\0';
            count++;
        }
        closedir(d);
    }
    if (count > 1)
        qsort(list, count, sizeof *list, entry_cmp);
    int found = 0;
    for (size_t i = 0; i < count; i++) {
        if (i > 0 && strcmp(list[i].name, list[i - 1].name) == 0)
            continue;
        found++;
        if (fn)
            fn(user, list[i].path);
    }
    for (size_t i = 0; i < count; i++) {
        free(list[i].name);
        free(list[i].path);
    }
    free(list);
    return found;
}
