/* Where lavalamp looks for themes, backends and video modules: user, system, installed and,
   when the program runs from its build tree, the build and source trees. */
#ifndef LAVA_PATHS_H
#define LAVA_PATHS_H

#include <stddef.h>

/* Room for far more directories than any system names: a 16-entry $XDG_DATA_DIRS is ordinary
   on NixOS and Guix. */
#define LAVA_PATHS_MAX 512
#define LAVA_PATHS_TEXT 65536
#define LAVA_PATH_MAX 4096 /* bytes of one directory's name */

typedef struct lava_path_list {
    const char *dirs[LAVA_PATHS_MAX]; /* each a string in text */
    int count;
    size_t used;                      /* bytes of text taken */
    char text[LAVA_PATHS_TEXT];
} lava_path_list;

/* Theme directories in search order: $XDG_CONFIG_HOME/lavalamp/themes (default
   ~/.config/...), each $XDG_DATA_DIRS/lavalamp/themes, the installed datadir, and the source
   tree's themes/ when running from the build tree. */
void lava_paths_themes(lava_path_list *list);

/* Backend directories: extra (from --backend-dir, may be NULL), $LAVALAMP_BACKEND_PATH
   (colon-separated), the installed libdir/lavalamp/backends, the build tree's backends/. */
void lava_paths_backends(lava_path_list *list, const char *extra);

/* The first entry of a colon-separated list that is not an absolute path (such entries are
   skipped: code is never loaded relative to the working directory), copied into entry; or
   NULL when there is none. */
const char *lava_paths_first_relative(const char *colon_list, char *entry, size_t size);

/* Video module directories: the installed libdir/lavalamp/video, the build tree's video/. */
void lava_paths_video(lava_path_list *list);

/* The file make leaves in the build tree, beside the program: the source tree's path. */
#define LAVA_BUILD_TREE_MARK "lavalamp-build-tree"

/* 1 if the running program is the one in the build tree (its directory, or the one above
   for tests/ and bench/, holds LAVA_BUILD_TREE_MARK). */
int lava_paths_in_build_tree(void);

/* Appends dir to list if it is absolute and not yet there (and, past LAVA_PATHS_MAX entries or
   LAVA_PATHS_TEXT bytes, there is room). */
void lava_paths_add(lava_path_list *list, const char *dir);

#endif
