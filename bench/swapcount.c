/* LD_PRELOAD shim for bench/desktop.sh: counts a program's buffer swaps (GLX and EGL, since
   xscreensaver 6 hacks present through EGL) between the first swap and exit, and writes
   "frames SECONDS" to $SWAPCOUNT_OUT. lavalamp counts its own frames (--fps): SDL2 resolves
   its GL functions from libGL's own handle, past any preload. */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

typedef int (*swap_fn)(void *, unsigned long);

static long swaps;
static double first_swap;

static double monotonic(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static void report(void)
{
    const char *path = getenv("SWAPCOUNT_OUT");
    FILE *out = path ? fopen(path, "w") : NULL;
    if (!out)
        return;
    fprintf(out, "%ld %.3f\n", swaps, monotonic() - first_swap);
    fclose(out);
}

static void quit_on_signal(int sig)
{
    (void)sig;
    exit(0); /* runs report() */
}

static void count_swap(void)
{
    if (swaps++ == 0) {
        first_swap = monotonic();
        atexit(report);
        signal(SIGTERM, quit_on_signal);
        signal(SIGINT, quit_on_signal);
    }
}

void glXSwapBuffers(void *display, unsigned long drawable)
{
    static void (*real)(void *, unsigned long);
    if (!real)
        *(void **)&real = dlsym(RTLD_NEXT, "glXSwapBuffers");
    count_swap();
    if (real)
        real(display, drawable);
}

unsigned int eglSwapBuffers(void *display, void *surface)
{
    static unsigned int (*real)(void *, void *);
    if (!real)
        *(void **)&real = dlsym(RTLD_NEXT, "eglSwapBuffers");
    count_swap();
    return real ? real(display, surface) : 0;
}
