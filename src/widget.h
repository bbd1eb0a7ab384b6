/* The desk widget's settings file ($XDG_CONFIG_HOME/lavalamp/widget.cfg, libconfig): where
   the widget stands, its size, theme and backend. Written atomically; a broken file is
   reported with its line and never overwritten. */
#ifndef LAVA_WIDGET_H
#define LAVA_WIDGET_H

#include <stddef.h>

#define LAVA_WIDGET_FILE "widget.cfg"

typedef struct lava_widget_settings {
    int x, y, has_position;   /* top-left corner on the screen; has_position 0: not known */
    int width, height;        /* pixels, 16..16384 */
    int has_size;             /* the file gave the size (else the defaults, for a 1x screen) */
    char theme[4096];         /* theme name or path; "" for the default */
    char backend[64];         /* backend name; "" for the theme's */
    int on_top;               /* keep above other windows */
} lava_widget_settings;

/* The defaults: 200x400 (LAVA_WIDGET_WIDTH x LAVA_WIDGET_HEIGHT), no position, the default
   theme and its backend, not on top. */
void lava_widget_defaults(lava_widget_settings *s);

/* The settings file's path: $XDG_CONFIG_HOME/lavalamp/widget.cfg when XDG_CONFIG_HOME is
   absolute, else $HOME/.config/lavalamp/widget.cfg. Returns 0, or -1 if neither is set or
   the path does not fit. */
int lava_widget_path(char *path, size_t size);

/* Reads the file into s (defaults first). Returns 1 when read, 0 when there is no file
   (s holds the defaults), -1 when it is broken: err says "FILE:LINE: what is wrong" and s
   holds the defaults. Unknown keys are ignored, so older programs read newer files. */
int lava_widget_load(const char *path, lava_widget_settings *s, char *err, size_t err_size);

/* Writes s to path atomically (a temporary file in the same directory, then rename),
   creating the directory if needed. Returns 0, or -1 with a reason naming the path. */
int lava_widget_save(const char *path, const lava_widget_settings *s, char *err,
                     size_t err_size);

/* One widget per user: takes an exclusive lock on widget.lock beside path's file (two
   widgets would overwrite each other's settings). Returns the lock's descriptor, held until
   the process ends; -1 with "the widget is already running (pid N)" or why the lock could
   not be made. */
int lava_widget_lock(const char *path, char *err, size_t err_size);

#endif
