/* The desk widget's settings file: read with libconfig and checked key by key (a bad value
   is reported with its line), written atomically through a temporary file and rename. */
#include "widget.h"

#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <libconfig.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "files.h"
#include "theme.h"
#include "lavalamp/error.h"

#define WIDGET_MIN_SIDE 16
#define WIDGET_MAX_SIDE 16384
/* X11 coordinates are 16-bit: a window at x + width past 32767 wraps and vanishes. */
#define WIDGET_MAX_COORD (32767 - WIDGET_MAX_SIDE)
#define WIDGET_FILE_MAX (64 * 1024)

void lava_widget_defaults(lava_widget_settings *s)
{
    memset(s, 0, sizeof *s);
    s->width = LAVA_WIDGET_WIDTH;
    s->height = LAVA_WIDGET_HEIGHT;
}

int lava_widget_path(char *path, size_t size)
{
    const char *config = getenv("XDG_CONFIG_HOME");
    const char *home = getenv("HOME");
    int n;
    if (config && config[0] == '/')
        n = snprintf(path, size, "%s/lavalamp/" LAVA_WIDGET_FILE, config);
    else if (home && home[0] == '/')
        n = snprintf(path, size, "%s/.config/lavalamp/" LAVA_WIDGET_FILE, home);
    else
        return -1;
    return n > 0 && (size_t)n < size ? 0 : -1;
}

/* An integer key in [lo, hi]; absent is fine (*found = 0). */
static int read_int(config_t *cfg, const char *path, const char *key, int lo, int hi, int *out,
                    int *found, char *err, size_t n)
{
    config_setting_t *st = config_lookup(cfg, key);
    *found = 0;
    if (!st)
        return 0;
    int line = config_setting_source_line(st);
    if (config_setting_type(st) != CONFIG_TYPE_INT && config_setting_type(st) != CONFIG_TYPE_INT64)
        return lava_fail(err, n, "%s:%d: %s must be a whole number", path, line, key);
    long long v = config_setting_get_int64(st);
    if (v < lo || v > hi)
        return lava_fail(err, n, "%s:%d: %s must be between %d and %d, got %lld", path, line, key,
                         lo, hi, v);
    *out = (int)v;
    *found = 1;
    return 0;
}

static int read_string(config_t *cfg, const char *path, const char *key, char *out,
                       size_t out_size, char *err, size_t n)
{
    config_setting_t *st = config_lookup(cfg, key);
    if (!st)
        return 0;
    int line = config_setting_source_line(st);
    const char *v = config_setting_get_string(st);
    if (!v)
        return lava_fail(err, n, "%s:%d: %s must be a string in double quotes", path, line, key);
    if (strlen(v) >= out_size)
        return lava_fail(err, n, "%s:%d: %s is longer than %zu characters", path, line, key,
                         out_size - 1);
    snprintf(out, out_size, "%s", v);
    return 0;
}

static int read_settings(config_t *cfg, const char *path, lava_widget_settings *s, char *err,
                         size_t n)
{
    int fx = 0, fy = 0, fw = 0, fh = 0;
    if (read_int(cfg, path, "x", -WIDGET_MAX_COORD, WIDGET_MAX_COORD, &s->x, &fx, err, n) ||
        read_int(cfg, path, "y", -WIDGET_MAX_COORD, WIDGET_MAX_COORD, &s->y, &fy, err, n) ||
        read_int(cfg, path, "width", WIDGET_MIN_SIDE, WIDGET_MAX_SIDE, &s->width, &fw, err, n) ||
        read_int(cfg, path, "height", WIDGET_MIN_SIDE, WIDGET_MAX_SIDE, &s->height, &fh, err,
                 n) ||
        read_string(cfg, path, "theme", s->theme, sizeof s->theme, err, n) ||
        read_string(cfg, path, "backend", s->backend, sizeof s->backend, err, n))
        return -1;
    s->has_position = fx && fy;
    s->has_size = fw || fh;
    for (const char *p = s->backend; *p; p++)
        if (!(isalnum((unsigned char)*p) || *p == '_' || *p == '-'))
            return lava_fail(err, n, "%s:%d: backend \"%s\": a backend name has only letters, "
                             "digits, '_' and '-'",
                             path, config_setting_source_line(config_lookup(cfg, "backend")),
                             s->backend);
    config_setting_t *st = config_lookup(cfg, "on_top");
    if (st) {
        if (config_setting_type(st) != CONFIG_TYPE_BOOL)
            return lava_fail(err, n, "%s:%d: on_top must be true or false", path,
                             config_setting_source_line(st));
        s->on_top = config_setting_get_bool(st);
    }
    return 0;
}

int lava_widget_load(const char *path, lava_widget_settings *s, char *err, size_t n)
{
    lava_widget_defaults(s);
    char *text;
    size_t len;
    if (lava_file_read(path, WIDGET_FILE_MAX, "the widget's settings", &text, &len, err, n) != 0)
        return errno == ENOENT ? 0 : -1;
    config_t cfg;
    config_init(&cfg);
    int rc;
    if (memchr(text, '\0', len)) {
        rc = lava_fail(err, n, "%s: contains a NUL byte (not a text file?)", path);
    } else if (lava_config_check_text(path, text, err, n) != 0) {
        rc = -1;
    } else if (config_read_string(&cfg, text) != CONFIG_TRUE) {
        rc = lava_fail(err, n, "%s:%d: %s", path, config_error_line(&cfg),
                       config_error_text(&cfg) ? config_error_text(&cfg) : "unreadable");
    } else {
        lava_widget_settings read;
        lava_widget_defaults(&read);
        rc = read_settings(&cfg, path, &read, err, n);
        if (rc == 0) {
            *s = read;
            rc = 1;
        }
    }
    config_destroy(&cfg);
    free(text);
    return rc;
}

/* mkdir -p for the directory part of path (new directories private, as XDG asks). */
static int make_parents(const char *path, char *err, size_t n)
{
    char dir[4096];
    if (snprintf(dir, sizeof dir, "%s", path) >= (int)sizeof dir)
        return lava_fail(err, n, "%s: path too long", path);
    char *slash = strrchr(dir, '/');
    if (!slash || slash == dir)
        return 0;
    *slash = '\0';
    for (char *p = dir + 1; ; p++) {
        if (*p == '/' || *p == '\0') {
            char c = *p;
            *p = '\0';
            if (mkdir(dir, 0700) != 0 && errno != EEXIST)
                return lava_fail(err, n, "cannot create %s: %s", dir, strerror(errno));
            *p = c;
            if (c == '\0')
                break;
        }
    }
    return 0;
}

static int clamp_int(int v, int lo, int hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

static int add_int(config_setting_t *root, const char *key, int v)
{
    config_setting_t *st = config_setting_add(root, key, CONFIG_TYPE_INT);
    return st && config_setting_set_int(st, v) == CONFIG_TRUE ? 0 : -1;
}

static int add_string(config_setting_t *root, const char *key, const char *v)
{
    config_setting_t *st = config_setting_add(root, key, CONFIG_TYPE_STRING);
    return st && config_setting_set_string(st, v) == CONFIG_TRUE ? 0 : -1;
}

int lava_widget_lock(const char *path, char *err, size_t n)
{
    if (make_parents(path, err, n) != 0)
        return -1;
    char lock[4096 + 16];
    const char *slash = strrchr(path, '/');
    int dir_len = slash ? (int)(slash - path) : 0;
    if (snprintf(lock, sizeof lock, "%.*s%swidget.lock", dir_len, path, slash ? "/" : "") >=
        (int)sizeof lock)
        return lava_fail(err, n, "%s: path too long", path);
    int fd = open(lock, O_RDWR | O_CREAT | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK, 0600);
    if (fd < 0)
        return lava_fail(err, n, "cannot make %s: %s", lock, strerror(errno));
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        int e = errno;
        char pid[32] = "";
        ssize_t got = read(fd, pid, sizeof pid - 1);
        pid[got > 0 ? got : 0] = '\0';
        pid[strcspn(pid, "\n")] = '\0';
        close(fd);
        if (e == EWOULDBLOCK)
            return lava_fail(err, n, "the widget is already running%s%s%s (one per user: it "
                             "keeps its settings in %s)", pid[0] ? " (pid " : "", pid,
                             pid[0] ? ")" : "", path);
        return lava_fail(err, n, "cannot lock %s: %s", lock, strerror(e));
    }
    char pid[32];
    int len = snprintf(pid, sizeof pid, "%ld\n", (long)getpid());
    if (ftruncate(fd, 0) != 0 || write(fd, pid, (size_t)len) != len) {
        /* The pid is only for the message; the lock holds without it. */
    }
    return fd;
}

int lava_widget_save(const char *path, const lava_widget_settings *s, char *err, size_t n)
{
    if (make_parents(path, err, n) != 0)
        return -1;
    config_t cfg;
    config_init(&cfg);
    config_setting_t *root = config_root_setting(&cfg);
    int bad = 0;
    /* Only what the loader accepts is written (a widget dragged down to 1x1 keeps 16x16),
       or the file would be refused from then on and never saved again. */
    if (s->has_position)
        bad |= add_int(root, "x", clamp_int(s->x, -WIDGET_MAX_COORD, WIDGET_MAX_COORD)) |
               add_int(root, "y", clamp_int(s->y, -WIDGET_MAX_COORD, WIDGET_MAX_COORD));
    bad |= add_int(root, "width", clamp_int(s->width, WIDGET_MIN_SIDE, WIDGET_MAX_SIDE)) |
           add_int(root, "height", clamp_int(s->height, WIDGET_MIN_SIDE, WIDGET_MAX_SIDE));
    if (s->theme[0])
        bad |= add_string(root, "theme", s->theme);
    if (s->backend[0])
        bad |= add_string(root, "backend", s->backend);
    config_setting_t *top = config_setting_add(root, "on_top", CONFIG_TYPE_BOOL);
    bad |= !top || config_setting_set_bool(top, s->on_top) != CONFIG_TRUE;
    if (bad) {
        config_destroy(&cfg);
        return lava_fail(err, n, "%s: out of memory", path);
    }

    lava_file_out out;
    if (lava_file_out_begin(&out, path, 1, err, n) != 0) {
        config_destroy(&cfg);
        return -1;
    }
    fputs("# lavalamp --widget: where the widget stands, its size, theme and backend.\n"
          "# Written by the widget when they change; edit it while the widget is not running.\n",
          out.f);
    config_write(&cfg, out.f);
    config_destroy(&cfg);
    if (lava_file_out_commit(&out, err, n) != 0)
        return -1;
    return 0;
}
