/* Lamp themes: loading (file or text) and the loader's "FILE:LINE: what is wrong" messages;
   unknown keys only warn; a theme can never make us read a file (theme_*.c do the steps). */
#include "theme_internal.h"
#include "files.h"
#include "lavalamp/error.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void vformat(char *out, size_t size, const char *file, int line, const char *fmt,
                    va_list ap)
{
    if (!out || size == 0)
        return;
    int n = line > 0 ? snprintf(out, size, "%s:%d: ", file, line)
                     : snprintf(out, size, "%s: ", file);
    if (n < 0)
        n = 0;
    if ((size_t)n < size)
        vsnprintf(out + n, size - (size_t)n, fmt, ap);
}

/* Writes "FILE:LINE: message" into the error buffer; returns -1 so callers can return it. */
int theme_fail(const theme_loader *ld, int line, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vformat(ld->err, ld->err_size, ld->file, line, fmt, ap);
    va_end(ap);
    return -1;
}

void theme_warn(const theme_loader *ld, int line, const char *fmt, ...)
{
    if (!ld->warn)
        return;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vformat(msg, sizeof msg, ld->file, line, fmt, ap);
    va_end(ap);
    ld->warn(ld->warn_user, msg);
}

const lava_theme_group *lava_theme_group_for(const lava_theme *theme, const char *backend)
{
    if (!theme || !backend)
        return NULL;
    int n = theme->group_count < LAVA_THEME_MAX_GROUPS ? theme->group_count
                                                        : LAVA_THEME_MAX_GROUPS;
    for (int i = 0; i < n; i++)
        if (strcmp(theme->groups[i].backend, backend) == 0)
            return &theme->groups[i];
    return NULL;
}

/* ---- Loading ----------------------------------------------------------------------------- */

int lava_theme_load_string(const char *text, const char *name, lava_theme *theme,
                           char *err, size_t err_size, lava_warn_fn *warn, void *warn_user)
{
    if (err && err_size)
        err[0] = '\0';
    theme_loader ld = { name ? name : "(theme)", err, err_size, warn, warn_user };
    if (!text || !theme)
        return theme_fail(&ld, 0, "no theme given");
    if (strlen(ld.file) >= sizeof theme->path)
        return theme_fail(&ld, 0, "file name too long");
    size_t len = strlen(text);
    if (len > THEME_FILE_MAX)
        return theme_fail(&ld, 0, "too large for a theme (at most %d bytes)", THEME_FILE_MAX);
    if (lava_theme_refuse_include(&ld, text) < 0)
        return -1;

    /* libconfig refuses a comment on the last line unless a newline ends it. */
    char *owned = NULL;
    if (len == 0 || text[len - 1] != '\n') {
        owned = malloc(len + 2);
        if (!owned)
            return theme_fail(&ld, 0, "out of memory");
        memcpy(owned, text, len);
        owned[len] = '\n';
        owned[len + 1] = '\0';
        text = owned;
    }
    /* Parsed into a copy: a failed load leaves the caller's theme as it was. */
    lava_theme *t = calloc(1, sizeof *t);
    if (!t) {
        free(owned);
        return theme_fail(&ld, 0, "out of memory");
    }
    config_t cfg;
    config_init(&cfg);
    int rc = -1;
    if (lava_theme_check_syntax(&ld, text) < 0) {
        /* message already in err */
    } else if (!config_read_string(&cfg, text)) {
        const char *what = config_error_text(&cfg) ? config_error_text(&cfg) : "syntax error";
        const char *hint = strstr(what, "mismatched element type") ?
            " (write numbers in an array alike: 2.0, not 2, next to 1.5; or use a list ( ... ))"
            : "";
        theme_fail(&ld, config_error_line(&cfg) > 0 ? config_error_line(&cfg) : 1, "%s%s", what,
                   hint);
    } else if (lava_theme_parse(&ld, config_root_setting(&cfg), t) == 0) {
        snprintf(t->path, sizeof t->path, "%s", ld.file);
        *theme = *t;
        rc = 0;
    }
    config_destroy(&cfg);
    free(t);
    free(owned);
    return rc;
}

int lava_theme_load(const char *path, lava_theme *theme, char *err, size_t err_size,
                    lava_warn_fn *warn, void *warn_user)
{
    if (err && err_size)
        err[0] = '\0';
    if (!path || !path[0]) {
        lava_fail(err, err_size, "no theme file given");
        return -1;
    }
    char *text;
    size_t n;
    if (lava_file_read(path, THEME_FILE_MAX, "a theme", &text, &n, err, err_size) != 0)
        return -1;
    /* libconfig would stop at a NUL and parse only what came before: refuse it instead. */
    const char *nul = memchr(text, '\0', n);
    if (nul) {
        int line = 1;
        for (const char *p = text; p < nul; p++)
            line += *p == '\n';
        free(text);
        lava_fail(err, err_size, "%s:%d: contains a NUL byte (not a text file?)", path, line);
        return -1;
    }
    int rc = lava_theme_load_string(text, path, theme, err, err_size, warn, warn_user);
    free(text);
    return rc;
}
