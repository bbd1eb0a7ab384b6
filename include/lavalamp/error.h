/* The one way lavalamp writes a one-line reason into a caller's buffer, shared by the core,
   the video modules and the backends (header-only: each is its own shared object). */
#ifndef LAVALAMP_ERROR_H
#define LAVALAMP_ERROR_H

#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>

/* Writes the formatted reason into err (when err is not NULL and n > 0, truncated to fit)
   and returns -1, so a failing call can `return lava_fail(err, n, "...", ...);`. */
#if defined(__GNUC__)
static inline int lava_fail(char *err, size_t n, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
#endif
static inline int lava_fail(char *err, size_t n, const char *fmt, ...)
{
    if (err && n) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(err, n, fmt, ap);
        va_end(ap);
    }
    return -1;
}

#endif
