/* Backend plugin loading: absolute paths only, dlopen(RTLD_NOW|RTLD_LOCAL), permissions and
   ABI checked before the descriptor is trusted. */
#ifndef LAVA_PLUGIN_H
#define LAVA_PLUGIN_H

#include <stddef.h>
#include "lavalamp/backend.h"

typedef struct lava_plugin {
    void *handle;
    lava_backend backend;     /* the plugin's descriptor, fields past its struct_size zeroed */
    char path[4096];
} lava_plugin;

/* Whether code at path may be loaded, before any of it runs: an absolute path whose
   target (links resolved) is a regular file and, with every directory above it, is owned by
   root or the user and not writable by group or others (a sticky directory above it may be:
   /tmp). Gives the resolved path to dlopen, or -1 with "PATH: refused: why". For backends
   and video modules alike. */
int lava_plugin_trust(const char *path, char *resolved, size_t size, char *err, size_t n);

/* Loads the plugin at an absolute path. Refuses what lava_plugin_trust refuses, a missing descriptor symbol, an ABI major other than ours,
   a descriptor smaller than ABI 1.0's or one missing a required hook. Returns 0, or -1 with
   a message naming the path (and both ABI versions when they are the problem). */
int lava_plugin_open(const char *path, lava_plugin *plugin, char *err, size_t err_size);

/* Finds NAME.so along the backend directories (extra_dir first, may be NULL) and loads it.
   On failure the message names the backend, each path tried and why it was refused. */
int lava_plugin_find(const char *name, const char *extra_dir, lava_plugin *plugin,
                     char *err, size_t err_size);

void lava_plugin_close(lava_plugin *plugin);

/* Calls fn for every loadable backend along the directories (a name found twice: the first
   wins), in name order; refused files are reported through refused (may be NULL). */
typedef void lava_plugin_list_fn(void *user, const lava_plugin *plugin);
typedef void lava_plugin_refused_fn(void *user, const char *message);
int lava_plugin_list(const char *extra_dir, lava_plugin_list_fn *fn,
                     lava_plugin_refused_fn *refused, void *user);

#endif
