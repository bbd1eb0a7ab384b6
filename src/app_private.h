/* The program's private parts, shared by src/app*.c: its state (one lamp session, the video,
   the view, input and the widget's settings) and the calls between its files. */
#ifndef LAVA_APP_PRIVATE_H
#define LAVA_APP_PRIVATE_H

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
#include "lamp_light.h"
#include "lathe.h"
#include "params.h"
#include "paths.h"
#include "plugin.h"
#include "raytrace.h"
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
#define LAVA_APP_MAX_MONITORS 16      /* lamps on one screen, one a monitor */
/* The widget's menu text: screen pixels a font pixel on an ordinary screen (twice that on a
   2x one), less where the window is too narrow for it. */
#define MENU_TEXT_SCALE 2

/* Set by SIGINT, SIGTERM and SIGHUP. Atomic, not only sig_atomic_t: the window's worker
   thread reads it too (run_steps); a lock-free atomic int is safe to write from a handler. */
extern atomic_int lava_app_quit_signal;

typedef struct lava_app {
    const lava_options *opt;
    const char *program;
    int argc;                   /* the command line, for the lamps of other monitors */
    char **argv;

    /* The lamp: theme, backend, simulation and the frame made from it (session.h). */
    lava_session s;
    lava_session_config session_config;
    /* Non-finite values: the scene restarts from its seed; the first is logged, the rest
       counted. restart_failed: the backend would not start again (the lamp goes on). */
    unsigned long restarts;
    int restart_failed;
    int warm_start;             /* --start warm: each new simulation is run ahead to flow */
    lava_watch theme_watch;     /* the theme's file: an edit reloads it */

    float wax_cell_pixels;      /* the session's wax: its surface cells' size on screen */
    lava_look look;             /* --look: how much of the lamp's light is modelled */
    unsigned look_off;          /* ... and the effects of it left out (LAVA_EFFECT_*) */
    lava_lamp_light lamp_light; /* the bulb's light past the wax shown (the lit look) */
    lava_surface_fields trace_fields; /* --look raytrace: the wax's fields of the frame traced */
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
    int stats_error;     /* errno of the first --stats line that could not be written */

    int paused, diagnostics, fullscreen, visible, quit;
    int planar_view;            /* the camera was turned square-on to a planar frame */
    int held[4];                /* arrow keys held: left, right, up, down */
    lava_framestats frame_stats;
    int ws_lock;              /* the widget's one-per-user lock, held to the end */
    /* The lamps this process started on the other monitors (app_monitors.c). */
    pid_t monitor_pids[LAVA_APP_MAX_MONITORS];
    int monitor_of[LAVA_APP_MAX_MONITORS];
    int monitor_lamps;
    int lamp_a_monitor;         /* this run covers every monitor, one lamp (process) each */
    char overlay[64];         /* the --fps counter */
    char notice[256];         /* what a key just changed, or a warning, until notice_until */
    double notice_until;
    char overlay_lines[1024]; /* what is drawn: menu, or counter, notice and legend */
    /* A paused lamp is drawn again only when something it shows changed: an event (a key,
       the pointer, a resize, the window uncovered), the overlay's text, the lamp. */
    int redraw;
    char overlay_shown[1024];   /* the overlay text of the last frame shown */
    const lava_sim *sim_shown;
    unsigned lamp_shown;
    double surface_scale;       /* the frame budget's widening of the view-sized cell (1 = none) */
    double presented_at;        /* when the last frame's work was done and present began */
    /* --fps's render stages: frames shown so far, and the timed ones' presents (seconds
       summed, how many). */
    unsigned long frames_shown;
    double present_sum;
    int presents_timed;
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
    char menu[256];             /* its text */
    int screen_scale;           /* the desktop's scale: 1, or 2 on a HiDPI screen */
} lava_app;

/* app.c: the --quality level the running backend uses (asked for, or its own default). */
const char *lava_app_quality_in_use(const lava_app *a);
/* app.c: a seed for a run on screen without --seed: from /dev/urandom, else the clock. */
uint64_t lava_app_fresh_seed(void);
/* app_monitors.c: fullscreen on several monitors, a lamp of its own on each of the others. */
void lava_app_start_monitor_lamps(lava_app *a);
/* app_monitors.c: once a frame: a lamp the user quit on another monitor quits this one. */
void lava_app_check_monitor_lamps(lava_app *a);
/* app_monitors.c: ends the other monitors' lamps and waits for them. */
void lava_app_stop_monitor_lamps(lava_app *a);
/* app.c: monotonic seconds. */
double lava_app_now_seconds(void);
/* app.c: a simulation for the current theme and backend; 0, 1 or 2 (the exit status). */
int lava_app_create_sim(lava_app *a);
/* app_frame.c: one frame made and shown on this thread; 0 or -1. */
int lava_app_draw_frame(lava_app *a);
/* app_switch.c: the first usable backend instead of a missing one; 0 or -1. */
int lava_app_fall_back_backend(lava_app *a, const char *missing);
/* app_loop.c: one window frame, its next made by the worker while this one is drawn. */
int lava_app_pipeline_frame(lava_app *a, lava_worker *worker, int steps,
                            double *work_done);
/* app_loop.c: the headless run into PNG files; the exit status. */
int lava_app_run_headless(lava_app *a);
/* app_loop.c: the window's loop until quit; the exit status. */
int lava_app_run_window(lava_app *a);
/* app_frame.c: draws and presents wax in the lamp (with the frame's diagnostics when
   with_frame); 0 or -1. */
int lava_app_show_frame(lava_app *a, const lava_geometry *wax, float wax_cell_pixels,
                        int with_frame);
/* app_frame.c: turns the camera square-on to a planar frame the first time; 1 if it turned. */
int lava_app_turn_square_on(lava_app *a);
/* app.c: "lavalamp: MESSAGE" on stderr. */
void lava_app_error(const char *fmt, ...);
/* app_frame.c: what this frame asks of the backend (the view, diagnostics or surface). */
void lava_app_frame_demand(const lava_app *a, lava_demand *demand);
/* app_input.c: every pending window event. */
void lava_app_handle_events(lava_app *a);
/* app_frame.c: the backend's frame and its wax into the session. */
void lava_app_make_frame(lava_app *a, lava_demand *demand, int may_turn_camera);
/* app_input.c: a key while the widget's menu is open. */
void lava_app_menu_key(lava_app *a, int key);
/* app_switch.c: B, the next backend that runs this lamp. */
void lava_app_next_backend(lava_app *a);
/* app_switch.c: T, the next theme that loads. */
void lava_app_next_theme(lava_app *a);
/* app_frame.c: whether a paused lamp must be drawn again (see lava_app.redraw). */
int lava_app_still_needs_frame(lava_app *a);
/* app_loop.c: the --fps summary line. */
void lava_app_print_fps(const lava_app *a, double seconds);
/* app_frame.c: the lamp's geometry and camera for the current theme (angles kept). */
void lava_app_rebuild_lamp(lava_app *a);
/* app_switch.c: loads the theme again when its file was saved. */
void lava_app_reload_theme_if_changed(lava_app *a);
/* app_switch.c: the widget keeps the theme by name, or by path. */
void lava_app_remember_theme(lava_app *a);
/* app_frame.c: physics steps, with --stats lines and a restart after a non-finite value. */
void lava_app_run_steps(lava_app *a, int steps);
/* app_frame.c: with a warm start, runs a new simulation ahead until its wax flows. */
void lava_app_warm_up(lava_app *a);
/* app_input.c: the widget's always-on-top, flipped. */
void lava_app_toggle_on_top(lava_app *a);
/* app.c: "lavalamp: warning: MESSAGE" on stderr (a lava_warn_fn). */
void lava_app_warn_to_stderr(void *user, const char *message);
/* app_input.c: the widget's settings changed; they are written a moment later. */
void lava_app_widget_changed(lava_app *a);
/* app_input.c: opens the widget's menu. */
void lava_app_widget_menu(lava_app *a);
/* app.c: writes the widget's settings file (unless it was broken). */
void lava_app_widget_save(lava_app *a);
/* app_frame.c: the --stats CSV header line. */
void lava_app_write_stats_header(FILE *f);

#endif
