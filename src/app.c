/* The program: loads theme, backend and video module, then runs the main loop (window,
   fullscreen saver, desk widget, someone else's window, or headless), turning each backend
   frame into a scene for the renderer. */
#include "app.h"

#include <dlfcn.h>
#include <errno.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "budget.h"
#include "camera.h"
#include "framestats.h"
#include "geometry.h"
#include "gridview.h"
#include "image.h"
#include "lathe.h"
#include "params.h"
#include "paths.h"
#include "plugin.h"
#include "session.h"
#include "stepper.h"
#include "surface.h"
#include "theme.h"
#include "video/video.h"
#include "watch.h"
#include "widget.h"
#include "worker.h"

#define ROTATE_KEY_SPEED 1.6f        /* radians per second while an arrow key is held */
#define DRAG_RADIANS_PER_PIXEL 0.008f
#define ZOOM_PER_PIXEL 0.006f
#define ZOOM_PER_WHEEL_STEP 0.9f
#define SAVER_MOTION_PIXELS 8        /* saver: pointer motion beyond this quits */
#define SAVER_SETTLE_SECONDS 0.5     /* saver: motion counts this long after the first frame */
#define CLICK_SLOP_PIXELS 4.0f       /* a right press that moves less than this is a click */
#define HIDDEN_POLL_SECONDS 0.1      /* hidden or minimised: look for events this often */
#define WIDGET_SAVE_DELAY 1.0        /* widget: write settings this long after a change */

/* Atomic, not only sig_atomic_t: the window's worker thread reads it too (run_steps). A
   lock-free atomic int is safe to write from a signal handler. */
static atomic_int quit_signal;

static void on_signal(int sig)
{
    quit_signal = sig;
}

typedef struct app {
    const lava_options *opt;
    const char *program;

    /* The lamp: theme, backend, simulation and the frame made from it (session.h). */
    lava_session s;
    lava_session_config session_config;
    /* Non-finite values: the scene restarts from its seed; the first is logged, the rest
       counted. restart_failed: the backend would not start again (the lamp goes on). */
    unsigned long restarts;
    int restart_failed;
    lava_watch theme_watch;     /* the theme's file: an edit reloads it */

    float wax_cell_pixels;      /* the session's wax: its surface cells' size on screen */
    /* The window's pipelined frames (pipeline_frame) draw this while the worker makes the
       next into `wax`; valid for the simulation and lamp it was made from. */
    lava_geometry wax_shown;
    float wax_shown_cell_pixels;
    int wax_shown_valid;
    const lava_sim *wax_shown_sim;
    unsigned wax_shown_lamp;
    int job_steps;              /* the worker's job: steps, then a frame for this demand */
    lava_demand job_demand;
    double job_done_at;

    void *video_handle;
    const lava_video_module *vm;
    lava_video *video;
    int width, height;
    lava_camera camera;

    lava_stepper stepper;
    double next_stats_time;
    FILE *stats;

    int paused, diagnostics, fullscreen, visible, quit;
    int planar_view;            /* the camera was turned square-on to a planar frame */
    int held[4];                /* arrow keys held: left, right, up, down */
    lava_framestats frame_stats;
    char overlay[64];
    double surface_scale;       /* the frame budget's widening of the view-sized cell (1 = none) */
    double presented_at;        /* when the last frame's work was done and present began */
    int show_grid;              /* G: the surface's cells drawn as wire lines */
    int grid_said;              /* "no surface grid" said for this backend */
    lava_grid_view grid_view;

    /* Saver: where the pointer was first seen; motion beyond a few pixels from it quits. */
    int have_pointer, pointer_x0, pointer_y0;
    double saver_armed_at;      /* when motion starts to count; 0 before the first frame */
    /* Right button: how far it travelled since pressed (a short one is a click). */
    int right_down;
    float right_travel;

    /* Widget: its settings file. writable = 0 when it is broken (never overwritten). */
    lava_widget_settings ws;
    char ws_path[4096];
    int ws_writable, ws_dirty;
    double ws_changed_at;
    int on_top;
    int menu_open;              /* the widget's menu is shown */
    char menu[160];             /* its text */
} app;

static void warn_to_stderr(void *user, const char *message)
{
    (void)user;
    fprintf(stderr, "lavalamp: warning: %s\n", message);
}

static void note_to_stderr(void *user, const char *message)
{
    (void)user;
    fprintf(stderr, "lavalamp: %s\n", message);
}

static void error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("lavalamp: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static double now_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* ---- Lists --------------------------------------------------------------------------------- */

static void print_theme(void *user, const char *path)
{
    (void)user;
    static lava_theme t; /* large: keep it off the stack */
    char err[4096 + 256];
    if (lava_theme_load(path, &t, err, sizeof err, NULL, NULL) == 0)
        printf("%-14s %-52s %s\n", t.name, t.description, path);
    else
        printf("%-14s %-52s %s\n", "(broken)", err, path);
}

static void print_backend(void *user, const lava_plugin *p)
{
    (void)user;
    printf("%s - %s\n  file: %s (ABI %u.%u)\n  parameters:\n", p->backend.name,
           p->backend.description, p->path, p->backend.abi_major, p->backend.abi_minor);
    lava_params_print(stdout, p->backend.params, p->backend.param_count, "    ");
    printf("  quality levels:\n");
    lava_params_print_presets(stdout, &p->backend, "    ");
}

static void print_refused(void *user, const char *message)
{
    (void)user;
    fprintf(stderr, "lavalamp: %s\n", message);
}

static int list_backends(const lava_options *opt)
{
    int n = lava_plugin_list(opt->backend_dir, print_backend, print_refused, NULL);
    printf("surface parameters (the host's, for every backend that draws wax as metaballs):\n");
    lava_params_print(stdout, lava_host_params, LAVA_HOST_PARAM_COUNT, "    ");
    if (n == 0) {
        lava_path_list dirs;
        lava_paths_backends(&dirs, opt->backend_dir);
        error("no backends found; searched:");
        for (int i = 0; i < dirs.count; i++)
            fprintf(stderr, "  %s\n", dirs.dirs[i]);
        return 1;
    }
    return 0;
}

/* ---- Theme, backend, video ------------------------------------------------------------------ */

static int load_theme(app *a, const char *name_or_path)
{
    char err[8192];
    if (lava_session_load_theme(&a->s, name_or_path, err, sizeof err) != 0) {
        error("%s", err);
        return -1;
    }
    return 0;
}

/* The --quality level the running backend uses: the one asked for, or its own default. */
static const char *quality_in_use(const app *a)
{
    lava_quality q = a->opt->quality;
    return lava_cli_quality_name(q == LAVA_QUALITY_BACKEND_DEFAULT
                                     ? lava_params_default_quality(a->s.backend) : q);
}

/* Creates the simulation for the current theme and backend. Returns 0, 1 or 2 (exit status). */
static int create_sim(app *a)
{
    char err[8192];
    int r = lava_session_start(&a->s, err, sizeof err);
    if (r != 0) {
        error("%s", err);
        return r;
    }
    a->next_stats_time = 1.0;
    return 0;
}

static int open_video(app *a, const char *name, const lava_video_config *config)
{
    lava_path_list dirs;
    lava_paths_video(&dirs);
    char why[8192] = "";
    size_t used = 0;
    for (int i = 0; i < dirs.count; i++) {
        char path[4096 + 64];
        snprintf(path, sizeof path, "%s/%s.so", dirs.dirs[i], name);
        void *h = dlopen(path, RTLD_NOW | RTLD_LOCAL);
        if (!h) {
            const char *e = dlerror();
            used += (size_t)snprintf(why + used, used < sizeof why ? sizeof why - used : 0,
                                     "\n  %s", e ? e : path);
            continue;
        }
        const lava_video_module *vm = dlsym(h, LAVA_VIDEO_SYMBOL);
        if (!vm || vm->abi != LAVA_VIDEO_ABI) {
            used += (size_t)snprintf(why + used, used < sizeof why ? sizeof why - used : 0,
                                     "\n  %s: not a video module of this lavalamp", path);
            dlclose(h);
            continue;
        }
        char err[4096] = "";
        lava_video *v = vm->open(config, err, sizeof err);
        if (!v) {
            if (config->foreign_window || config->foreign_root)
                error("cannot draw into the %s: %s", config->foreign_root ? "root window"
                      : "given window", err);
            else if (config->fullscreen || strcmp(name, "sdl") == 0)
                error("cannot open a window: %s (use --headless to render without a display)",
                      err);
            else
                error("cannot start headless rendering: %s", err);
            dlclose(h);
            return -1;
        }
        a->video_handle = h;
        a->vm = vm;
        a->video = v;
        return 0;
    }
    error("video module '%s' not found:%s", name, why);
    return -1;
}

/* ---- Scene ----------------------------------------------------------------------------------- */

static void rebuild_lamp(app *a)
{
    if (lava_session_rebuild_lamp(&a->s) != 0)
        error("out of memory building the lamp's geometry");
    float yaw = a->camera.yaw, pitch = a->camera.pitch;
    int keep_angles = a->s.lamp_serial > 1;
    lava_session_camera(&a->s, a->width, a->height, &a->camera);
    if (keep_angles)
        lava_camera_set_angles(&a->camera, yaw, pitch);
}

/* The part of the glass on screen and its projected height, for the frame's demand. */
static void view_demand(const app *a, lava_demand *d)
{
    lava_session_view_demand(&a->s, &a->camera, a->width, a->height, a->opt->rate, d);
}

static int turn_square_on(app *a)
{
    return lava_session_face_planar(&a->s, &a->camera, &a->planar_view);
}

/* The backend's frame and the wax for the current state of the simulation, into a->s.wax.
   may_turn_camera: a planar frame may turn the camera square-on here (only while no other
   thread reads the camera). */
static void make_frame(app *a, lava_demand *demand, int may_turn_camera)
{
    lava_session_make_view_frame(&a->s, &a->camera, may_turn_camera ? &a->planar_view : NULL,
                                 a->width, a->height, a->opt->rate, demand, a->surface_scale);
    a->wax_cell_pixels = lava_session_cell_pixels(&a->s, demand, &a->camera, a->height);
}

static void frame_demand(const app *a, lava_demand *demand)
{
    view_demand(a, demand);
    demand->wants = a->diagnostics ? LAVA_WANT_DIAGNOSTICS : LAVA_WANT_SURFACE;
    if (a->show_grid)
        demand->wants |= LAVA_WANT_SURFACE;
}

/* Draws and presents `wax` in the lamp. with_frame: the backend's diagnostics and the grid
   view come from a->s.frame, which must then be the frame `wax` was built from. */
static int show_frame(app *a, const lava_geometry *wax, float wax_cell_pixels, int with_frame)
{
    const lava_diag_line *lines = with_frame ? a->s.frame.lines : NULL;
    uint32_t line_count = with_frame ? a->s.frame.line_count : 0;
    if (with_frame && a->show_grid) {
        if (a->s.frame.group_count == 0 && a->s.frame.mesh_count > 0 && !a->grid_said) {
            fprintf(stderr, "lavalamp: backend %s draws its own meshes: there is no surface "
                    "grid to show\n", a->s.backend->name);
            a->grid_said = 1;
        }
        /* A cap keeps a far too fine grid from drawing millions of lines. */
        if (lava_grid_view_build(&a->grid_view, wax, a->s.surface_first, a->s.surface_cell,
                                 lines, line_count, 200000) == 0) {
            lines = a->grid_view.lines;
            line_count = a->grid_view.line_count;
        }
    }

    lava_scene s;
    lava_session_scene(&a->s, &a->camera, wax, wax_cell_pixels, &s);
    if (with_frame) {
        s.points = a->s.frame.points;
        s.point_count = a->s.frame.point_count;
        s.boxes = a->s.frame.boxes;
        s.box_count = a->s.frame.box_count;
    }
    s.lines = lines;
    s.line_count = line_count;
    s.overlay_text = a->menu_open ? a->menu
                   : a->opt->fps && a->opt->mode != LAVA_MODE_HEADLESS ? a->overlay : NULL;
    char err[4096];
    if (a->vm->draw(a->video, &s, err, sizeof err) != 0) {
        error("rendering failed: %s", err);
        return -1;
    }
    a->presented_at = now_seconds();
    a->vm->present(a->video);
    return 0;
}

/* One frame made and shown on this thread. */
static int draw_frame(app *a)
{
    lava_demand demand;
    frame_demand(a, &demand);
    make_frame(a, &demand, 1);
    return show_frame(a, &a->s.wax, a->wax_cell_pixels, 1);
}

/* ---- Simulation time --------------------------------------------------------------------------- */

static void write_stats_header(FILE *f)
{
    fprintf(f, "time,blobs,splits,merges,collisions,wax_centre_height,pool_fraction,"
               "highest_wax,mean_speed,mean_temperature,outside_glass,non_finite,pool_dome,substeps\n");
}

static void write_stats_line(app *a)
{
    lava_stats st;
    lava_session_stats(&a->s, &st);
    fprintf(a->stats, "%.3f,%u,%llu,%llu,%llu,%.4f,%.4f,%.4f,%.4f,%.4f,%llu,%llu,%.4f,%llu\n",
            a->s.sim_time, st.blob_count, (unsigned long long)st.splits,
            (unsigned long long)st.merges, (unsigned long long)st.collisions,
            st.wax_centre_height, st.pool_fraction, st.highest_wax, st.mean_speed,
            st.mean_temperature, (unsigned long long)st.outside_glass,
            (unsigned long long)st.non_finite, st.pool_dome, (unsigned long long)st.substeps);
}

/* What the backend's own count says (a backend without get_stats cannot be asked). */
static int sim_is_finite(const app *a)
{
    lava_stats st;
    if (lava_session_stats(&a->s, &st) != 0)
        return 1;
    return st.non_finite == 0 && isfinite(st.wax_centre_height) && isfinite(st.highest_wax) &&
           isfinite(st.mean_speed) && isfinite(st.mean_temperature);
}

/* A screensaver must not die of a NaN: the scene starts again from its seed, with the same
   lamp and parameters. The host's clock (and --stats) runs on. */
static void restart_if_non_finite(app *a)
{
    if (a->restart_failed || sim_is_finite(a))
        return;
    if (a->restarts == 0)
        error("backend '%s' produced a non-finite value after %.2f simulated seconds; "
              "restarting the scene from seed %llu (further restarts are only counted)",
              a->s.backend->name, a->s.sim_time, (unsigned long long)a->opt->seed);
    char err[8192];
    lava_sim *fresh = lava_session_new_sim(&a->s, err, sizeof err);
    if (!fresh) {
        error("backend '%s' could not restart: %s; the lamp goes on as it is",
              a->s.backend->name, err[0] ? err : "(no reason given)");
        a->restart_failed = 1;
        return;
    }
    a->s.backend->destroy(a->s.sim);
    a->s.sim = fresh;
    a->restarts++;
}

static void run_steps(app *a, int steps)
{
    for (int i = 0; i < steps && !quit_signal; i++) {
        lava_session_step(&a->s, a->stepper.step);
        if (a->stats && a->s.sim_time + 1e-9 >= a->next_stats_time) {
            write_stats_line(a);
            a->next_stats_time += 1.0;
            restart_if_non_finite(a);   /* so --stats shows a bad value at most once */
        }
    }
    /* And once a frame, before it is drawn. */
    if (steps > 0)
        restart_if_non_finite(a);
}

/* ---- Input --------------------------------------------------------------------------------------- */

static void set_host_param(app *a, int index, double value)
{
    const lava_param_desc *p = &lava_host_params[index];
    a->s.values.host[index] = fmin(p->max, fmax(p->min, value));
}

/* Widget: remember that the settings changed; they are written a moment later. */
static void widget_changed(app *a)
{
    if (a->opt->mode != LAVA_MODE_WIDGET)
        return;
    a->ws_dirty = 1;
    a->ws_changed_at = now_seconds();
}

static void next_theme(app *a);
static void next_backend(app *a);
static void reload_theme_if_changed(app *a);
static void widget_menu(app *a);
static void menu_key(app *a, int key);
static void toggle_on_top(app *a);
#define MENU_ENTRIES 5
/* The widget menu's entries, one a line, as the keys that choose them. */
static const int menu_keys[MENU_ENTRIES] = { 't', 'b', 'o', 'q', LAVA_KEY_ESCAPE };

static void handle_key(app *a, int key, int down)
{
    int arrow = key == LAVA_KEY_LEFT ? 0 : key == LAVA_KEY_RIGHT ? 1 : key == LAVA_KEY_UP ? 2
              : key == LAVA_KEY_DOWN ? 3 : -1;
    if (arrow >= 0) {
        a->held[arrow] = down;
        return;
    }
    if (!down)
        return;
    switch (key) {
    case 'q': case LAVA_KEY_ESCAPE: a->quit = 1; break;
    case 'p': a->paused = !a->paused; break;
    case 'r': a->diagnostics = !a->diagnostics; break;
    case 'g': a->show_grid = !a->show_grid; break;
    case 'f':
        a->fullscreen = !a->fullscreen;
        a->vm->set_fullscreen(a->video, a->fullscreen);
        break;
    case 't': next_theme(a); break;
    case 'b': next_backend(a); break;
    case 'm':
        if (a->opt->mode == LAVA_MODE_WIDGET)
            widget_menu(a);
        break;
    case 'o':
        if (a->opt->mode == LAVA_MODE_WIDGET)
            toggle_on_top(a);
        break;
    case 'a': set_host_param(a, LAVA_HOST_ISO_THRESHOLD,
                             a->s.values.host[LAVA_HOST_ISO_THRESHOLD] + 0.05); break;
    case 'z': set_host_param(a, LAVA_HOST_ISO_THRESHOLD,
                             a->s.values.host[LAVA_HOST_ISO_THRESHOLD] - 0.05); break;
    case 's': set_host_param(a, LAVA_HOST_GRID_CELL, a->s.surface_cell * 1.25); break;
    case 'x': set_host_param(a, LAVA_HOST_GRID_CELL, a->s.surface_cell / 1.25); break;
    default: break;
    }
}

/* --saver: a key, a button or the pointer moving more than a few pixels from where it was
   first seen ends the run (key releases do not: the key that started us may come up). */
static void saver_event(app *a, const lava_event *ev)
{
    switch (ev->type) {
    case LAVA_EVENT_QUIT: case LAVA_EVENT_KEY: case LAVA_EVENT_BUTTON:
        a->quit = 1;
        break;
    case LAVA_EVENT_MOTION: case LAVA_EVENT_DRAG:
        /* Going fullscreen makes motion of its own (SDL may report the pointer at the
           window's centre): only motion once the lamp has been up a moment counts. */
        if (a->saver_armed_at == 0.0 || now_seconds() < a->saver_armed_at)
            break;
        if (!a->have_pointer) {
            a->have_pointer = 1;
            a->pointer_x0 = ev->x;
            a->pointer_y0 = ev->y;
        } else if (abs(ev->x - a->pointer_x0) > SAVER_MOTION_PIXELS ||
                   abs(ev->y - a->pointer_y0) > SAVER_MOTION_PIXELS) {
            a->quit = 1;
        }
        break;
    case LAVA_EVENT_RESIZE:
        a->width = ev->width;
        a->height = ev->height;
        lava_camera_set_viewport(&a->camera, ev->width, ev->height);
        break;
    case LAVA_EVENT_VISIBILITY: a->visible = ev->visible; break;
    default: break;
    }
}

static void handle_events(app *a)
{
    const lava_options *o = a->opt;
    int widget = o->mode == LAVA_MODE_WIDGET;
    reload_theme_if_changed(a);   /* a saved theme file is an event too */
    lava_event ev;
    while (a->vm->poll_event(a->video, &ev)) {
        if (o->saver && o->mode != LAVA_MODE_FOREIGN) {
            saver_event(a, &ev);
            continue;
        }
        switch (ev.type) {
        case LAVA_EVENT_QUIT: a->quit = 1; break;
        case LAVA_EVENT_KEY:
            if (a->menu_open)
                menu_key(a, ev.key);
            else
                handle_key(a, ev.key, 1);
            break;
        case LAVA_EVENT_KEY_UP: handle_key(a, ev.key, 0); break;
        case LAVA_EVENT_BUTTON:
            if (ev.button == 3) {
                a->right_down = 1;
                a->right_travel = 0.0f;
            }
            break;
        case LAVA_EVENT_BUTTON_UP:
            if (a->menu_open) {
                /* A click on an entry chooses it; any other click closes the menu. */
                int line = ev.button == 1 && a->vm->text_line_at
                               ? a->vm->text_line_at(a->video, ev.x, ev.y) : -1;
                menu_key(a, line >= 0 && line < MENU_ENTRIES ? menu_keys[line] : LAVA_KEY_ESCAPE);
            } else if (ev.button == 3 && a->right_down && a->right_travel < CLICK_SLOP_PIXELS &&
                       widget) {
                widget_menu(a);
            }
            if (ev.button == 3)
                a->right_down = 0;
            break;
        case LAVA_EVENT_DRAG:
            if (ev.button == 1) {
                lava_camera_orbit(&a->camera, ev.dx * DRAG_RADIANS_PER_PIXEL,
                                  ev.dy * DRAG_RADIANS_PER_PIXEL);
            } else if (ev.button == 3) {
                a->right_travel += fabsf(ev.dx) + fabsf(ev.dy);
                /* In the widget a short right press opens the menu: zoom only past it. */
                if (!widget || a->right_travel >= CLICK_SLOP_PIXELS)
                    lava_camera_zoom(&a->camera, expf(ev.dy * ZOOM_PER_PIXEL));
            }
            break;
        case LAVA_EVENT_WHEEL:
            lava_camera_zoom(&a->camera, ev.dy > 0 ? ZOOM_PER_WHEEL_STEP
                                                   : 1.0f / ZOOM_PER_WHEEL_STEP);
            break;
        case LAVA_EVENT_RESIZE:
            a->width = ev.width;
            a->height = ev.height;
            lava_camera_set_viewport(&a->camera, ev.width, ev.height);
            if (widget && (a->ws.width != ev.width || a->ws.height != ev.height)) {
                a->ws.width = ev.width;
                a->ws.height = ev.height;
                widget_changed(a);
            }
            break;
        case LAVA_EVENT_MOVED:
            if (widget && (!a->ws.has_position || a->ws.x != ev.x || a->ws.y != ev.y)) {
                a->ws.x = ev.x;
                a->ws.y = ev.y;
                a->ws.has_position = 1;
                widget_changed(a);
            }
            break;
        case LAVA_EVENT_VISIBILITY: a->visible = ev.visible; break;
        case LAVA_EVENT_MOTION: break;
        }
    }
}

typedef struct theme_paths { char (*paths)[4096]; int count, capacity; } theme_paths;

static void collect_theme(void *user, const char *path)
{
    theme_paths *tp = user;
    if (tp->count == tp->capacity) {
        int cap = tp->capacity ? tp->capacity * 2 : 16;
        void *p = realloc(tp->paths, (size_t)cap * sizeof tp->paths[0]);
        if (!p)
            return;
        tp->paths = p;
        tp->capacity = cap;
    }
    snprintf(tp->paths[tp->count++], sizeof tp->paths[0], "%s", path);
}

/* The widget keeps a theme by name when the search path finds it under that name, else by
   path (a theme given as a file). */
static void remember_theme(app *a)
{
    char found[4096], err[256];
    if (lava_theme_find(a->s.theme.name, found, sizeof found, err, sizeof err) == 0 &&
        strcmp(found, a->s.theme.path) == 0)
        snprintf(a->ws.theme, sizeof a->ws.theme, "%s", a->s.theme.name);
    else
        snprintf(a->ws.theme, sizeof a->ws.theme, "%s", a->s.theme.path);
}

/* Puts theme t in place, with a new simulation in its bottle, and watches its file.
   Returns 0, or -1 with the old theme and simulation still running. */
static int switch_theme(app *a, const lava_theme *t)
{
    static lava_theme previous; /* large: keep it off the stack */
    previous = a->s.theme;
    lava_sim *previous_sim = a->s.sim;
    lava_param_values previous_values = a->s.values;
    a->s.theme = *t;
    a->s.sim = NULL;
    if (create_sim(a) != 0) {
        a->s.theme = previous;
        a->s.sim = previous_sim;
        a->s.values = previous_values;
        lava_theme_lamp(&a->s.theme, &a->s.lamp);
        return -1;
    }
    a->s.backend->destroy(previous_sim);
    rebuild_lamp(a);
    fprintf(stderr, "lavalamp: theme %s (%s)\n", a->s.theme.name, a->s.theme.path);
    remember_theme(a);
    widget_changed(a);
    if (strcmp(a->theme_watch.path, a->s.theme.path) != 0)
        lava_watch_file(&a->theme_watch, a->s.theme.path);
    return 0;
}

/* T: the next theme in name order; the simulation restarts in the new bottle. A theme that
   fails to load is reported and skipped. */
static void next_theme(app *a)
{
    theme_paths tp = {0};
    lava_theme_list(collect_theme, &tp);
    int current = -1;
    for (int i = 0; i < tp.count; i++)
        if (strcmp(tp.paths[i], a->s.theme.path) == 0)
            current = i;
    static lava_theme candidate;
    for (int k = 1; k <= tp.count; k++) {
        const char *path = tp.paths[(current + k + tp.count) % tp.count];
        char err[8192];
        if (lava_theme_load(path, &candidate, err, sizeof err, warn_to_stderr, NULL) != 0) {
            error("%s", err);
            continue;
        }
        if (switch_theme(a, &candidate) == 0)
            break;
    }
    free(tp.paths);
}

/* The theme's file was saved: load it again. A broken edit is reported (FILE:LINE: ...)
   and the lamp goes on with the theme it had. */
static void reload_theme_if_changed(app *a)
{
    if (!lava_watch_changed(&a->theme_watch))
        return;
    static lava_theme candidate;
    char err[8192];
    if (lava_theme_load(a->theme_watch.path, &candidate, err, sizeof err, warn_to_stderr,
                        NULL) != 0) {
        error("%s (the lamp keeps the theme it had)", err);
        return;
    }
    if (switch_theme(a, &candidate) != 0)
        error("%s: the lamp keeps the theme it had", a->theme_watch.path);
}

typedef struct backend_names { char names[64][64]; int count; } backend_names;

static void collect_backend(void *user, const lava_plugin *p)
{
    backend_names *bn = user;
    if (bn->count < 64)
        snprintf(bn->names[bn->count++], sizeof bn->names[0], "%s", p->backend.name);
}

/* B: the next backend in name order, for the same lamp; one that cannot load, or refuses
   the theme's or the command line's parameters, is reported and skipped. */
static void next_backend(app *a)
{
    static backend_names bn;
    bn.count = 0;
    lava_plugin_list(a->opt->backend_dir, collect_backend, NULL, &bn);
    int current = -1;
    for (int i = 0; i < bn.count; i++)
        if (strcmp(bn.names[i], a->s.backend->name) == 0)
            current = i;
    int tries = current >= 0 ? bn.count - 1 : bn.count;
    for (int k = 1; k <= tries; k++) {
        const char *name = bn.names[(current + k + bn.count) % bn.count];
        static lava_plugin candidate;
        char err[16384];
        if (lava_plugin_find(name, a->opt->backend_dir, &candidate, err, sizeof err) != 0) {
            error("%s", err);
            continue;
        }
        lava_plugin previous = a->s.plugin;
        lava_sim *previous_sim = a->s.sim;
        lava_param_values previous_values = a->s.values;
        a->s.plugin = candidate;
        a->s.backend = &a->s.plugin.backend;
        a->s.sim = NULL;
        if (create_sim(a) != 0) {
            lava_plugin_close(&a->s.plugin);
            a->s.plugin = previous;
            a->s.backend = &a->s.plugin.backend;
            a->s.sim = previous_sim;
            a->s.values = previous_values;
            continue;
        }
        previous.backend.destroy(previous_sim);
        lava_plugin_close(&previous);
        a->planar_view = 0;
        a->grid_said = 0;
        fprintf(stderr, "lavalamp: backend %s (%s), quality %s\n", a->s.backend->name,
                a->s.plugin.path, quality_in_use(a));
        snprintf(a->ws.backend, sizeof a->ws.backend, "%s", a->s.backend->name);
        widget_changed(a);
        break;
    }
}

/* The widget's menu (a right click, or M): drawn as overlay text in the window's corner, one
   entry a line; a click on an entry or its key chooses it, anything else closes it. Drawn by
   the lamp's own renderer, so it needs no toolkit and no X fonts, and the lamp goes on
   moving behind it. */
static void menu_text(app *a)
{
    snprintf(a->menu, sizeof a->menu, "%-14s T\n%-14s B\n%-14s O\n%-14s Q\n%-13s Esc",
             "Next theme", "Next backend", a->on_top ? "Not on top" : "Always on top", "Quit",
             "Close");
}

static void widget_menu(app *a)
{
    a->menu_open = 1;
    a->right_down = 0;
    menu_text(a);
}

static void toggle_on_top(app *a)
{
    a->on_top = !a->on_top;
    if (a->vm->set_on_top)
        a->vm->set_on_top(a->video, a->on_top);
    a->ws.on_top = a->on_top;
    widget_changed(a);
}

/* A key while the menu is open: its entry's action (T, B, O, Q), then the menu closes; Esc
   (or any other key) only closes it. */
static void menu_key(app *a, int key)
{
    a->menu_open = 0;
    switch (key) {
    case 't': next_theme(a); break;
    case 'b': next_backend(a); break;
    case 'o': toggle_on_top(a); break;
    case 'q': a->quit = 1; break;
    default: break;
    }
}

/* Writes the widget's settings unless the file was broken when we started. */
static void widget_save(app *a)
{
    if (a->opt->mode != LAVA_MODE_WIDGET || !a->ws_writable)
        return;
    char err[4096 + 256];
    if (lava_widget_save(a->ws_path, &a->ws, err, sizeof err) != 0) {
        error("%s", err);
        a->ws_writable = 0;   /* said once; the lamp goes on */
    }
    a->ws_dirty = 0;
}

/* ---- Main loops ---------------------------------------------------------------------------------- */

static int write_png(app *a, const char *path, unsigned char *rgb)
{
    char err[4096 + 256];
    if (a->vm->read_rgb(a->video, rgb, a->width, a->height) != 0) {
        error("could not read the rendered image back");
        return -1;
    }
    if (lava_image_write_png(path, rgb, a->width, a->height, err, sizeof err) != 0) {
        error("%s", err);
        return -1;
    }
    return 0;
}

static int run_headless(app *a)
{
    const lava_options *o = a->opt;
    long frames = o->frames ? o->frames : 1;
    const char *pattern = o->output ? o->output : LAVA_DEFAULT_OUTPUT;
    int numbered = lava_cli_output_conversions(pattern) == 1;
    unsigned char *rgb = malloc((size_t)a->width * (size_t)a->height * 3);
    if (!rgb) {
        error("out of memory for a %dx%d image", a->width, a->height);
        return 1;
    }
    double frame_sim = o->time_scale / o->rate;
    int status = 0;
    char name[4096 + 64] = "";
    for (long f = 1; f <= frames && !quit_signal; f++) {
        double t0 = now_seconds();
        reload_theme_if_changed(a);
        /* Simulated time, not wall time, drives a headless run: steps are never dropped. */
        run_steps(a, lava_stepper_advance_simulated(&a->stepper, frame_sim));
        if (draw_frame(a) != 0) {
            status = 1;
            break;
        }
        int last = f == frames;
        if (numbered || last) {
            if (lava_cli_output_name(pattern, f, name, sizeof name) != 0) {
                error("--output %s: the file name for frame %ld is too long", pattern, f);
                status = 1;
                break;
            }
            if (write_png(a, name, rgb) != 0) {
                status = 1;
                break;
            }
        }
        lava_framestats_add(&a->frame_stats, now_seconds() - t0);
    }
    free(rgb);
    if (status == 0 && !quit_signal)
        printf("lavalamp: wrote %s%s (%dx%d, %.2f simulated seconds)\n",
               numbered ? "frames up to " : "", name, a->width, a->height, a->s.sim_time);
    return status;
}

static void sleep_until(double deadline)
{
    double left = deadline - now_seconds();
    if (left <= 0)
        return;
    struct timespec ts = {(time_t)left, (long)((left - floor(left)) * 1e9)};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR && !quit_signal)
        ;
}

/* The worker's part of a pipelined frame: the physics and surface of the next frame. */
static void next_frame_job(void *arg)
{
    app *a = arg;
    run_steps(a, a->job_steps);
    make_frame(a, &a->job_demand, 0);
    a->job_done_at = now_seconds();
}

/* One window frame. With a worker, and nothing on screen that reads the backend's frame
   (diagnostics, the grid view), the worker steps and surfaces the next frame while this
   thread draws the one made last time: one frame later on screen, and on llvmpipe (which
   draws on the CPU) the surface no longer waits for the drawing or the drawing for it.
   The physics is the same either way; only when it is shown changes. Sets *work_done to when
   both this frame's drawing (up to present) and its physics and surface were done. */
static int pipeline_frame(app *a, lava_worker *worker, int steps, double *work_done)
{
    int pipelined = worker && !a->diagnostics && !a->show_grid;
    if (!pipelined || !a->wax_shown_valid || a->wax_shown_sim != a->s.sim ||
        a->wax_shown_lamp != a->s.lamp_serial) {
        /* Serial: this frame's state, made and drawn here. A pipelined frame next time
           starts from it. */
        run_steps(a, steps);
        int status = draw_frame(a);
        *work_done = a->presented_at;
        lava_geometry swap = a->wax_shown;
        a->wax_shown = a->s.wax;
        a->s.wax = swap;
        a->wax_shown_cell_pixels = a->wax_cell_pixels;
        a->wax_shown_valid = pipelined && status == 0;
        a->wax_shown_sim = a->s.sim;
        a->wax_shown_lamp = a->s.lamp_serial;
        return status;
    }
    a->job_steps = steps;
    frame_demand(a, &a->job_demand);
    lava_worker_start(worker, next_frame_job, a);
    int status = show_frame(a, &a->wax_shown, a->wax_shown_cell_pixels, 0);
    lava_worker_wait(worker);
    *work_done = fmax(a->presented_at, a->job_done_at);
    turn_square_on(a);
    lava_geometry swap = a->wax_shown;
    a->wax_shown = a->s.wax;
    a->s.wax = swap;
    a->wax_shown_cell_pixels = a->wax_cell_pixels;
    a->wax_shown_sim = a->s.sim;
    return status;
}

static int window_loop(app *a, lava_worker *worker)
{
    const lava_options *o = a->opt;
    double last = now_seconds(), shown = last;
    unsigned long shown_frames = 0;
    double frame_period = 1.0 / o->rate;
    long frames = 0;
    /* The frame budget (budget.h) coarsens the surface, then lowers the backend's least
       substeps through its own live parameter; it starts afresh with every simulation (a new
       theme or backend). */
    lava_budget budget;
    const lava_sim *budgeted = NULL;
    unsigned budgeted_lamp = 0;   /* a new theme may reuse the old simulation's address */
    int substep_index = -1;
    double substeps_full = 0.0, substeps_now = 0.0;
    while (!a->quit && !quit_signal) {
        double t0 = now_seconds();
        handle_events(a);
        if (a->s.sim != budgeted || a->s.lamp_serial != budgeted_lamp) {
            budgeted = a->s.sim;
            budgeted_lamp = a->s.lamp_serial;
            substep_index = a->s.backend->set_param ? lava_budget_substep_param(a->s.backend) : -1;
            const lava_param_desc *p = substep_index >= 0 ? &a->s.backend->params[substep_index]
                                                          : NULL;
            substeps_full = substeps_now = p ? a->s.values.backend[substep_index] : 0.0;
            /* "As fast as possible" (--delay 0, --rate 1000) has no budget to keep: a
               budget of 1 ms would only coarsen the lamp to its floor. */
            lava_budget_init(&budget, o->rate >= LAVA_RATE_AS_FAST_AS_POSSIBLE ? 0.0 : frame_period,
                             p ? lava_budget_substep_levels(substeps_full, p->min) : 0);
        }
        double wall = t0 - last;
        last = t0;
        float turn = ROTATE_KEY_SPEED * (float)fmin(wall, LAVA_MAX_FRAME_TIME);
        if (a->held[0] || a->held[1] || a->held[2] || a->held[3])
            lava_camera_orbit(&a->camera, turn * (float)(a->held[1] - a->held[0]),
                              turn * (float)(a->held[3] - a->held[2]));
        /* Hidden, minimised or fully covered: no frames and no physics (nobody would see
           either); the lamp goes on where it stopped, and since the loop still wakes every
           HIDDEN_POLL_SECONDS the first frame back counts for no more than that. */
        int steps = !a->paused && a->visible
                        ? lava_stepper_advance(&a->stepper, wall, o->time_scale) : 0;
        if (a->visible) {
            /* The budget widens the view-sized cell (a cell set with --set or S/X stays). */
            a->surface_scale = lava_budget_surface_scale(&budget);
            /* The work only: a swap waiting for the display's refresh is not an overrun. */
            double work_done;
            if (pipeline_frame(a, worker, steps, &work_done) != 0)
                return 1;
            frames++;
            if (o->saver && a->saver_armed_at == 0.0)
                a->saver_armed_at = now_seconds() + SAVER_SETTLE_SECONDS;
            double spent = now_seconds() - t0;
            lava_framestats_add(&a->frame_stats, spent);
            if (lava_budget_frame(&budget, work_done - t0) != 0) {
                if (substep_index >= 0) {
                    const lava_param_desc *p = &a->s.backend->params[substep_index];
                    double v = lava_budget_substeps(&budget, substeps_full, p->min,
                                                    p->type == LAVA_PARAM_INT);
                    char err[256];
                    if (v != substeps_now &&
                        a->s.backend->set_param(a->s.sim, (uint32_t)substep_index, v, err,
                                              sizeof err) == 0)
                        substeps_now = v;
                }
                if (o->fps)
                    fprintf(stderr, "lavalamp: frame budget %.1f ms: level %d, surface cells "
                            "x%.2f, least %s %g\n", frame_period * 1000.0, budget.level,
                            lava_budget_surface_scale(&budget),
                            substep_index >= 0 ? a->s.backend->params[substep_index].key
                                               : "substeps", substeps_now);
            }
            shown_frames++;
            if (t0 - shown >= 0.5) {
                snprintf(a->overlay, sizeof a->overlay, "%.1f FPS", shown_frames / (t0 - shown));
                shown = t0;
                shown_frames = 0;
            }
        }
        if (a->ws_dirty && t0 - a->ws_changed_at >= WIDGET_SAVE_DELAY)
            widget_save(a);
        if (o->frames && frames >= o->frames)
            break;
        sleep_until(t0 + (a->visible ? frame_period : fmax(frame_period, HIDDEN_POLL_SECONDS)));
    }
    return 0;
}

/* A worker thread when one can be had; without one every frame is made and drawn here. */
static int run_window(app *a)
{
    lava_worker *worker = lava_worker_create();
    int status = window_loop(a, worker);
    lava_worker_destroy(worker);
    return status;
}

static void print_fps(const app *a, double seconds)
{
    const lava_framestats *s = &a->frame_stats;
    fprintf(stderr, "lavalamp: frames %lu  seconds %.2f  fps %.1f  frame time mean %.2f ms, "
            "99th percentile %.1f ms\n", s->frames, seconds,
            seconds > 0 ? s->frames / seconds : 0.0, lava_framestats_mean(s) * 1000.0,
            lava_framestats_quantile(s, 0.99) * 1000.0);
}

/* ---- Entry --------------------------------------------------------------------------------------- */

/* The window someone else gave us: --window-id, else with --root $XSCREENSAVER_WINDOW (hex
   or decimal, as the daemon and its settings preview set it), else the root window. */
static int foreign_target(const lava_options *o, unsigned long *id, int *root)
{
    *id = o->window_id;
    *root = 0;
    if (*id)
        return 0;
    const char *env = getenv("XSCREENSAVER_WINDOW");
    if (env && env[0]) {
        if (lava_cli_window_id(env, id) != 0) {
            error("$XSCREENSAVER_WINDOW=%s is not an X window id", env);
            return -1;
        }
        return 0;
    }
    *root = 1;
    return 0;
}

/* Widget: reads widget.cfg; a broken one is reported and left alone (defaults are used and
   the file is never written over). */
static void widget_load(app *a)
{
    lava_widget_defaults(&a->ws);
    if (lava_widget_path(a->ws_path, sizeof a->ws_path) != 0) {
        error("widget: neither $XDG_CONFIG_HOME nor $HOME is set; settings will not be kept");
        return;
    }
    char err[4096 + 256];
    int rc = lava_widget_load(a->ws_path, &a->ws, err, sizeof err);
    if (rc < 0) {
        error("%s", err);
        error("widget: starting with the default settings; %s is left as it is", a->ws_path);
        return;
    }
    a->ws_writable = 1;
}

/* The theme's backend is not there: the first usable one in name order runs instead, so a
   lamp (a screensaver) still starts. Returns 0, or -1 if none could. */
static int fall_back_backend(app *a, const char *missing)
{
    static backend_names bn;
    bn.count = 0;
    lava_plugin_list(a->opt->backend_dir, collect_backend, NULL, &bn);
    for (int i = 0; i < bn.count; i++) {
        char err[16384];
        if (strcmp(bn.names[i], missing) == 0 ||
            lava_plugin_find(bn.names[i], a->opt->backend_dir, &a->s.plugin, err, sizeof err) != 0)
            continue;
        a->s.backend = &a->s.plugin.backend;
        if (create_sim(a) == 0) {
            fprintf(stderr, "lavalamp: theme %s asks for backend '%s'; using '%s' (%s) instead\n",
                    a->s.theme.name, missing, a->s.backend->name, a->s.plugin.path);
            return 0;
        }
        lava_plugin_close(&a->s.plugin);
        a->s.backend = NULL;
    }
    error("no other backend could run theme %s either", a->s.theme.name);
    return -1;
}

static int start(app *a)
{
    const lava_options *o = a->opt;
    int widget = o->mode == LAVA_MODE_WIDGET;
    if (widget)
        widget_load(a);
    /* The command line wins over the widget's file; what the file names but cannot be
       had any more (a deleted theme, a removed backend) falls back to the defaults. */
    const char *kept_theme = widget && !o->theme && a->ws.theme[0] ? a->ws.theme : NULL;
    if (kept_theme) {
        char err[8192];
        if (lava_session_load_theme(&a->s, kept_theme, err, sizeof err) != 0) {
            error("%s (widget: using the default theme)", err);
            kept_theme = NULL;
        }
    }
    if (!kept_theme && load_theme(a, o->theme ? o->theme : LAVA_DEFAULT_THEME) != 0)
        return 1;
    const char *name = o->backend ? o->backend : a->s.theme.backend;
    char err[16384];
    int found = -1;
    if (widget && !o->backend && a->ws.backend[0]) {
        found = lava_plugin_find(a->ws.backend, o->backend_dir, &a->s.plugin, err, sizeof err);
        if (found != 0)
            error("%s (widget: using the theme's backend)", err);
    }
    if (found != 0 && lava_plugin_find(name, o->backend_dir, &a->s.plugin, err, sizeof err) != 0) {
        error("%s", err);
        /* Asked for by name: that backend or nothing. */
        if (o->backend || fall_back_backend(a, name) != 0)
            return o->backend ? 2 : 1;
    } else {
        a->s.backend = &a->s.plugin.backend;
        int status = create_sim(a);
        if (status != 0)
            return status;
    }
    lava_watch_file(&a->theme_watch, a->s.theme.path);

    a->surface_scale = 1.0;
    if (lava_session_ensure_surface(&a->s) != 0) {
        error("out of memory");
        return 1;
    }
    if (o->stats) {
        a->stats = fopen(o->stats, "w");
        if (!a->stats) {
            error("--stats %s: %s", o->stats, strerror(errno));
            return 1;
        }
        /* Whole lines only, even if the process is cut short (a lost X server ends it
           without flushing); and a soak can follow the file as it grows. */
        setvbuf(a->stats, NULL, _IOLBF, 0);
        write_stats_header(a->stats);
    }

    int headless = o->mode == LAVA_MODE_HEADLESS;
    lava_video_config vc = {
        .width = o->width ? o->width : LAVA_DEFAULT_WIDTH,
        .height = o->height ? o->height : LAVA_DEFAULT_HEIGHT,
        .x = o->x, .y = o->y, .has_position = o->has_position,
        .fullscreen = o->mode == LAVA_MODE_FULLSCREEN,
        .resizable = o->mode == LAVA_MODE_WINDOW,
        .vsync = 1,
        .title = widget ? "lavalamp widget" : "lavalamp",
        .hide_pointer = o->saver,
        .cover_screen = o->saver && o->mode == LAVA_MODE_FULLSCREEN,
        .allow_screensaver = o->saver || widget,
        .display_lost_status = o->saver || o->mode == LAVA_MODE_FOREIGN ? 0 : 1,
    };
    if (o->mode == LAVA_MODE_FOREIGN &&
        foreign_target(o, &vc.foreign_window, &vc.foreign_root) != 0)
        return 1;
    if (widget) {
        a->on_top = o->on_top || a->ws.on_top;
        if (!o->width) {
            vc.width = a->ws.width;
            vc.height = a->ws.height;
        }
        if (!o->has_position && a->ws.has_position) {
            vc.x = a->ws.x;
            vc.y = a->ws.y;
            vc.has_position = 1;
        }
        vc.borderless = 1;
        vc.drag_moves = 1;
        vc.see_through = 1;
        vc.on_top = a->on_top;
        /* What runs is what is kept: the command line's choices too. */
        remember_theme(a);
        snprintf(a->ws.backend, sizeof a->ws.backend, "%s", a->s.backend->name);
        a->ws.width = vc.width;
        a->ws.height = vc.height;
        a->ws.on_top = a->on_top;
        if (vc.has_position) {
            a->ws.x = vc.x;
            a->ws.y = vc.y;
            a->ws.has_position = 1;
        }
    }
    if (open_video(a, headless ? "osmesa" : "sdl", &vc) != 0)
        return 1;
    a->vm->get_size(a->video, &a->width, &a->height);
    a->fullscreen = vc.fullscreen;
    a->visible = 1;
    a->diagnostics = o->diagnostics;
    lava_stepper_init(&a->stepper, LAVA_PHYSICS_STEP, LAVA_MAX_FRAME_TIME,
                      LAVA_MAX_STEPS_PER_FRAME);
    rebuild_lamp(a);
    if (o->diagnostics)
        fprintf(stderr, "lavalamp: theme %s (%s), backend %s (%s), quality %s, GL %s\n",
                a->s.theme.name, a->s.theme.path, a->s.backend->name, a->s.plugin.path,
                quality_in_use(a), a->vm->gl_info(a->video));
    return 0;
}

static void finish(app *a)
{
    /* What the widget ends with is what it starts with next time. */
    if (a->video)
        widget_save(a);
    /* The video module stays mapped: GL drivers are not written to be unloaded (they keep
       threads and atexit handlers), and leak reports need their code to name it. */
    if (a->video)
        a->vm->close(a->video);
    lava_session_close(&a->s);
    lava_grid_view_free(&a->grid_view);
    lava_geometry_free(&a->wax_shown);
    lava_watch_close(&a->theme_watch);
    if (a->stats)
        fclose(a->stats);
    if (a->restarts > 1)
        error("the scene was restarted %lu times after non-finite values", a->restarts);
}

int lava_app_main(int argc, char **argv)
{
    const char *program = argc > 0 && argv[0] ? argv[0] : "lavalamp";
    const char *slash = strrchr(program, '/');
    program = slash ? slash + 1 : program;

    static lava_options opt;
    static app a;
    memset(&a, 0, sizeof a);
    quit_signal = 0;
    char err[1024];
    if (lava_cli_parse(argc, argv, &opt, err, sizeof err) != 0) {
        fprintf(stderr, "%s: %s\n", program, err);
        lava_cli_usage(stderr, program);
        return 2;
    }
    if (opt.show_help) {
        lava_cli_help(stdout, program);
        return 0;
    }
    if (opt.show_version) {
        printf("lavalamp %s (backend ABI %d.%d)\n", LAVA_VERSION, LAVA_ABI_MAJOR, LAVA_ABI_MINOR);
        return 0;
    }
    if (opt.list_themes) {
        int n = lava_theme_list(print_theme, NULL);
        if (n == 0) {
            error("no themes found");
            return 1;
        }
        return 0;
    }
    if (opt.list_backends)
        return list_backends(&opt);

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    /* Restart interrupted reads (an X connection read cut by SIGTERM is a "fatal IO error");
       nanosleep is never restarted, so the main loop still wakes at once. */
    sa.sa_flags = SA_RESTART;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);

    /* --display (xscreensaver's -display): SDL and Xlib both read $DISPLAY. */
    if (opt.display)
        setenv("DISPLAY", opt.display, 1);
    a.opt = &opt;
    a.program = program;
    a.session_config = (lava_session_config){
        .backend_dir = opt.backend_dir,
        .quality = opt.quality,
        .sets = opt.sets,
        .set_count = opt.set_count,
        .count = opt.count,
        .seed = opt.seed,
        .warn = warn_to_stderr,
        .note = note_to_stderr,
    };
    lava_session_init(&a.s, &a.session_config);
    int status = start(&a);
    if (status == 0) {
        double t0 = now_seconds();
        status = opt.mode == LAVA_MODE_HEADLESS ? run_headless(&a) : run_window(&a);
        if (opt.fps)
            print_fps(&a, now_seconds() - t0);
    }
    finish(&a);
    return status;
}
