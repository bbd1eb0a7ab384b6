/* Backend plugin loader. The checks run before any plugin code is trusted: absolute path,
   the file and every directory above it (links resolved) owned by root or the user and not
   writable by others, then the descriptor symbol and the ABI. */
#include "plugin.h"

#include <dirent.h>
#include <dlfcn.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "lavalamp/error.h"
#include "params.h"
#include "paths.h"

/* The descriptor as ABI 1.0 defined it: anything smaller cannot be a backend. */
#define LAVA_BACKEND_MIN_SIZE offsetof(lava_backend, get_stats)


static int owned_by_trusted(const struct stat *st)
{
    return st->st_uid == 0 || st->st_uid == geteuid();
}

int lava_plugin_trust(const char *path, char *resolved, size_t size, char *err, size_t n)
{
    if (!path || path[0] != '/')
        return lava_fail(err, n, "%s: refused: plugins are loaded from absolute paths only",
                         path ? path : "(null)");
    char real[PATH_MAX];
    if (!realpath(path, real))
        return lava_fail(err, n, "%s: %s", path, strerror(errno));
    if (strlen(real) >= size)
        return lava_fail(err, n, "%.64s...: path too long", path);
    struct stat st;
    if (stat(real, &st) != 0)
        return lava_fail(err, n, "%s: %s", path, strerror(errno));
    if (!S_ISREG(st.st_mode))
        return lava_fail(err, n, "%s: not a regular file", path);
    /* The checks apply to the file itself, wherever a link put it. */
    const char *shown = strcmp(real, path) == 0 ? "" : " (the link's target)";
    if (!owned_by_trusted(&st))
        return lava_fail(err, n, "%s: refused: the file%s is owned by uid %u, neither root nor "
                         "you", path, shown, (unsigned)st.st_uid);
    if (st.st_mode & (S_IWGRP | S_IWOTH))
        return lava_fail(err, n, "%s: refused: the file%s is writable by group or others "
                         "(mode %04o)", path, shown, (unsigned)(st.st_mode & 07777));
    /* Every directory up to the root: whoever may rename one may swap what is under it. A
       sticky one (/tmp) lets others add entries but not move ours. */
    char dir[PATH_MAX];
    snprintf(dir, sizeof dir, "%s", real);
    for (int level = 0;; level++) {
        char *slash = strrchr(dir, '/');
        if (slash == dir)
            slash[1] = '\0';
        else
            *slash = '\0';
        if (stat(dir, &st) != 0)
            return lava_fail(err, n, "%s: %s: %s", path, dir, strerror(errno));
        if (!owned_by_trusted(&st))
            return lava_fail(err, n, "%s: refused: the directory %s is owned by uid %u, neither "
                             "root nor you", path, dir, (unsigned)st.st_uid);
        int writable = (st.st_mode & (S_IWGRP | S_IWOTH)) != 0;
        if (writable && (level == 0 || !(st.st_mode & S_ISVTX)))
            return lava_fail(err, n, "%s: refused: the directory %s is writable by group or "
                             "others (mode %04o)", path, dir, (unsigned)(st.st_mode & 07777));
        if (strcmp(dir, "/") == 0)
            break;
    }
    snprintf(resolved, size, "%s", real);
    return 0;
}

/* What is wrong with the descriptor's parameter roles, or NULL: each role names a parameter
   of the table, the amount is whole, the substeps knob is live and not a switch. */
static const char *roles_problem(const lava_backend *b, char *why, size_t n)
{
    for (uint32_t r = 0; b->role_keys && r < b->role_count && r < LAVA_ROLE_COUNT; r++) {
        const char *key = b->role_keys[r];
        if (!key)
            continue;
        const char *role = lava_params_role_name((lava_param_role)r);
        int i = lava_params_index(b->params, b->param_count, key);
        if (i < 0)
            snprintf(why, n, "its %s role names '%.32s', which is no parameter", role, key);
        else if (r == LAVA_ROLE_AMOUNT && b->params[i].type != LAVA_PARAM_INT)
            snprintf(why, n, "its %s role names '%.32s', which is not an int", role, key);
        else if ((r == LAVA_ROLE_SUBSTEPS || r == LAVA_ROLE_STEP_RATE) &&
                 (!b->params[i].live || b->params[i].type == LAVA_PARAM_BOOL))
            snprintf(why, n, "its %s role names '%.32s', which is not a live number", role, key);
        else
            continue;
        return why;
    }
    return NULL;
}

/* Is name a --quality level for which the backend has a preset? */
static int is_a_level(const lava_backend *b, const char *name)
{
    int level = 0;
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
        level |= strcmp(name, lava_cli_quality_name((lava_quality)q)) == 0;
    for (uint32_t i = 0; level && b->presets && i < b->preset_count; i++)
        if (b->presets[i].name && strcmp(b->presets[i].name, name) == 0)
            return 1;
    return 0;
}

int lava_plugin_open(const char *path, lava_plugin *plugin, char *err, size_t n)
{
    memset(plugin, 0, sizeof *plugin);
    if (path && strlen(path) >= sizeof plugin->path)
        return lava_fail(err, n, "%.64s...: path too long", path);
    char real[PATH_MAX];
    if (lava_plugin_trust(path, real, sizeof real, err, n) != 0)
        return -1;

    dlerror();
    void *handle = dlopen(real, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        const char *why = dlerror();
        return lava_fail(err, n, "%s: cannot load: %s", path, why ? why : "unknown error");
    }
    const lava_backend *desc = dlsym(handle, LAVA_BACKEND_SYMBOL);
    if (!desc) {
        dlclose(handle);
        return lava_fail(err, n, "%s: not a lavalamp backend: no '%s' symbol (this lavalamp "
                         "speaks backend ABI %d.%d)", path, LAVA_BACKEND_SYMBOL, LAVA_ABI_MAJOR,
                         LAVA_ABI_MINOR);
    }
    if (desc->abi_major != LAVA_ABI_MAJOR) {
        lava_fail(err, n, "%s: incompatible backend: built for ABI %u.%u, this lavalamp speaks "
                  "ABI %d.%d", path, desc->abi_major, desc->abi_minor, LAVA_ABI_MAJOR,
                  LAVA_ABI_MINOR);
        dlclose(handle);
        return -1;
    }
    if (desc->struct_size < LAVA_BACKEND_MIN_SIZE) {
        lava_fail(err, n, "%s: broken backend: descriptor of %zu bytes, ABI %d.0 needs at least "
                  "%zu",
                  path, desc->struct_size, LAVA_ABI_MAJOR, (size_t)LAVA_BACKEND_MIN_SIZE);
        dlclose(handle);
        return -1;
    }
    /* Fields a newer host knows but an older plugin lacks stay zero (NULL hooks). */
    size_t copy = desc->struct_size < sizeof plugin->backend ? desc->struct_size
                                                             : sizeof plugin->backend;
    memcpy(&plugin->backend, desc, copy);
    const lava_backend *b = &plugin->backend;
    const char *missing = !b->name ? "name" : !b->create ? "create" : !b->step ? "step"
                        : !b->fill_frame ? "fill_frame" : !b->destroy ? "destroy"
                        : (b->param_count && !b->params) ? "params" : NULL;
    if (missing) {
        lava_fail(err, n, "%s: broken backend: its descriptor has no %s", path, missing);
        dlclose(handle);
        return -1;
    }
    for (uint32_t i = 0; i < b->param_count; i++) {
        const lava_param_desc *p = &b->params[i];
        if (!p->key || !(p->min <= p->def && p->def <= p->max)) {
            lava_fail(err, n, "%s: broken backend: parameter %u has no key or a default outside "
                      "its range", path, i);
            dlclose(handle);
            return -1;
        }
    }
    if (b->default_quality && !is_a_level(b, b->default_quality)) {
        lava_fail(err, n, "%s: broken backend: its default quality '%.32s' is not one of its "
                  "levels (low, medium, high, ultra, each in its presets)", path, b->default_quality);
        dlclose(handle);
        return -1;
    }
    char why[160];
    if (roles_problem(b, why, sizeof why)) {
        lava_fail(err, n, "%s: broken backend: %s", path, why);
        dlclose(handle);
        return -1;
    }
    if (!b->description)
        plugin->backend.description = "";
    plugin->handle = handle;
    snprintf(plugin->path, sizeof plugin->path, "%s", path);
    return 0;
}

void lava_plugin_close(lava_plugin *plugin)
{
    if (plugin->handle)
        dlclose(plugin->handle);
    memset(plugin, 0, sizeof *plugin);
}

static int valid_name(const char *name)
{
    if (!name || !name[0] || strlen(name) > 63)
        return 0;
    for (const char *p = name; *p; p++)
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9')
              || *p == '_' || *p == '-'))
            return 0;
    return 1;
}

int lava_plugin_find(const char *name, const char *extra_dir, lava_plugin *plugin,
                     char *err, size_t n)
{
    memset(plugin, 0, sizeof *plugin);
    if (!valid_name(name))
        return lava_fail(err, n, "backend '%s': a backend name has only letters, digits, '_' "
                         "and '-'",
                         name ? name : "");
    lava_path_list dirs;
    lava_paths_backends(&dirs, extra_dir);
    size_t used = (size_t)snprintf(err, n, "backend '%s' not found or unusable; searched:", name);
    for (int i = 0; i < dirs.count; i++) {
        char path[4096 + 80];
        snprintf(path, sizeof path, "%s/%s.so", dirs.dirs[i], name);
        char why[4096 + 256];
        if (access(path, F_OK) != 0) {
            snprintf(why, sizeof why, "%s (absent)", path);
        } else if (lava_plugin_open(path, plugin, why, sizeof why) == 0) {
            if (strcmp(plugin->backend.name, name) != 0) {
                snprintf(why, sizeof why, "%s: refused: it calls itself '%s'", path,
                         plugin->backend.name);
                lava_plugin_close(plugin);
            } else {
                return 0;
            }
        }
        if (used < n)
            used += (size_t)snprintf(err + used, n - used, "\n  %s", why);
    }
    if (dirs.count == 0 && used < n)
        snprintf(err + used, n - used, " (no directories)");
    if (used < n)
        snprintf(err + used, n - used, "\n(this lavalamp speaks backend ABI %d.%d)",
                 LAVA_ABI_MAJOR, LAVA_ABI_MINOR);
    return -1;
}

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

int lava_plugin_list(const char *extra_dir, lava_plugin_list_fn *fn,
                     lava_plugin_refused_fn *refused, void *user)
{
    lava_path_list dirs;
    lava_paths_backends(&dirs, extra_dir);
    char *names[256];
    int count = 0;
    for (int d = 0; d < dirs.count; d++) {
        DIR *dir = opendir(dirs.dirs[d]);
        if (!dir)
            continue;
        struct dirent *e;
        while ((e = readdir(dir)) != NULL && count < 256) {
            size_t len = strlen(e->d_name);
            if (len < 4 || strcmp(e->d_name + len - 3, ".so") != 0)
                continue;
            char name[256];
            snprintf(name, sizeof name, "%.*s", (int)(len - 3), e->d_name);
            if (!valid_name(name))
                continue;
            int seen = 0;
            for (int i = 0; i < count; i++)
                seen |= strcmp(names[i], name) == 0;
            if (!seen && (names[count] = strdup(name)) != NULL)
                count++;
        }
        closedir(dir);
    }
    qsort(names, (size_t)count, sizeof names[0], compare_names);
    int listed = 0;
    for (int i = 0; i < count; i++) {
        lava_plugin plugin;
        char err[4096];
        if (lava_plugin_find(names[i], extra_dir, &plugin, err, sizeof err) == 0) {
            fn(user, &plugin);
            lava_plugin_close(&plugin);
            listed++;
        } else if (refused) {
            refused(user, err);
        }
        free(names[i]);
    }
    return listed;
}
