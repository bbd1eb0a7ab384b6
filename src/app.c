/* The program's entry: the command line, the lists, the lamp session and the video module
   started (window, fullscreen saver, desk widget, someone else's window, or headless), the
   main loop (app_loop.c) run, and everything closed. */
#include "app_private.h"
#include "files.h"
#include "xscreensaver.h"

#include <fcntl.h>
#include <unistd.h>

atomic_int lava_app_quit_signal;

static void on_signal(int sig)
{
    lava_app_quit_signal = sig;
}

void lava_app_warn_to_stderr(void *user, const char *message)
{
    (void)user;
    fprintf(stderr, "lavalamp: warning: %s\n", message);
}

/* A warning while a lamp is on screen (a clamped --amount from xscreensaver's page, a theme
   key ignored) is shown on the lamp for a while too: a saver's stderr goes to a log nobody
   reads. */
#define WARNING_NOTICE_SECONDS 8.0

static void warn_user(void *user, const char *message)
{
    lava_app *a = user;
    lava_app_warn_to_stderr(NULL, message);
    if (a && a->opt && a->opt->mode != LAVA_MODE_HEADLESS) {
        /* In lines of about `line` characters, broken at spaces: a small window
           shows it whole. */
        const size_t line = 34;
        snprintf(a->notice, sizeof a->notice, "%s", message);
        char *start = a->notice, *space = NULL;
        for (char *p = a->notice; *p; p++) {
            if (*p == ' ')
                space = p;
            if ((size_t)(p - start) >= line && space) {
                *space = '\n';
                start = space + 1;
                space = NULL;
            }
        }
        a->notice_until = lava_app_now_seconds() + WARNING_NOTICE_SECONDS;
    }
}

static void note_to_stderr(void *user, const char *message)
{
    (void)user;
    fprintf(stderr, "lavalamp: %s\n", message);
}

void lava_app_error(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("lavalamp: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

double lava_app_now_seconds(void)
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
    printf("host parameters (the host's, for every backend: the surface drawn from metaballs, "
           "the room):\n");
    lava_params_print(stdout, lava_host_params, LAVA_HOST_PARAM_COUNT, "    ");
    if (n == 0) {
        lava_path_list dirs;
        lava_paths_backends(&dirs, opt->backend_dir);
        lava_app_error("no backends found; searched:");
        for (int i = 0; i < dirs.count; i++)
            fprintf(stderr, "  %s\n", dirs.dirs[i]);
        return 1;
    }
    return 0;
}

/* ---- Theme, backend, video ------------------------------------------------------------------ */

/* --theme random: one of every theme found (the user's own too), chosen by the seed, so a
   lamp on screen (a fresh seed) is a surprise and a headless run is still reproducible. */
typedef struct theme_pick {
    char paths[64][4096];
    int count;
} theme_pick;

static void collect_theme(void *user, const char *path)
{
    theme_pick *p = user;
    if (p->count < 64)
        snprintf(p->paths[p->count++], sizeof p->paths[0], "%s", path);
}

static int load_random_theme(lava_app *a)
{
    static theme_pick pick;
    pick.count = 0;
    lava_theme_list(collect_theme, &pick);
    /* splitmix64: neighbouring seeds pick unrelated themes. */
    uint64_t z = a->opt->seed + 0x9e3779b97f4a7c15ull;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    char err[8192] = "no themes found";
    for (int k = 0; k < pick.count; k++) {
        const char *path = pick.paths[(z + (uint64_t)k) % (uint64_t)pick.count];
        if (lava_session_load_theme(&a->s, path, err, sizeof err) == 0)
            return 0;
        lava_app_error("%s (--theme random: trying another)", err);
    }
    lava_app_error("--theme random: %s", err);
    return -1;
}

static int load_theme(lava_app *a, const char *name_or_path)
{
    if (strcmp(name_or_path, "random") == 0)
        return load_random_theme(a);
    char err[8192];
    if (lava_session_load_theme(&a->s, name_or_path, err, sizeof err) != 0) {
        lava_app_error("%s", err);
        return -1;
    }
    return 0;
}

/* The --quality level the running backend uses: the one asked for, or its own default. */
const char *lava_app_quality_in_use(const lava_app *a)
{
    lava_quality q = a->opt->quality;
    return lava_cli_quality_name(q == LAVA_QUALITY_BACKEND_DEFAULT
                                     ? lava_params_default_quality(a->s.backend) : q);
}

/* Creates the simulation for the current theme and backend. Returns 0, 1 or 2 (exit status). */
int lava_app_create_sim(lava_app *a)
{
    char err[8192];
    int r = lava_session_start(&a->s, err, sizeof err);
    if (r != 0) {
        lava_app_error("%s", err);
        return r;
    }
    a->next_stats_time = 1.0;
    return 0;
}

/* Whether the GL ("VERSION / RENDERER") rasterizes on the CPU: Mesa's llvmpipe, softpipe,
   swrast. The look is chosen by it: the full look costs a software rasterizer too much. */
static int software_gl(const char *info)
{
    return info && (strstr(info, "llvmpipe") || strstr(info, "softpipe") ||
                    strstr(info, "swrast"));
}

/* Opens the video module NAME: 0; -1 when it was found but could not open (why says so, as
   the user should read it); -2 when no usable file of it was found (why lists each path). */
static int open_video(lava_app *a, const char *name, const lava_video_config *config,
                      char *why, size_t why_size)
{
    lava_path_list dirs;
    lava_paths_video(&dirs);
    size_t used = (size_t)snprintf(why, why_size, "video module '%s' not found or refused; "
                                   "searched:", name);
    for (int i = 0; i < dirs.count; i++) {
        char path[4096 + 64], real[4096 + 64], refused[4096 + 256];
        snprintf(path, sizeof path, "%s/%s.so", dirs.dirs[i], name);
        if (access(path, F_OK) != 0) {
            used += (size_t)snprintf(why + used, used < why_size ? why_size - used : 0,
                                     "\n  %s (absent)", path);
            continue;
        }
        /* The same trust as a backend's: this code runs as the user. */
        if (lava_plugin_trust(path, real, sizeof real, refused, sizeof refused) != 0) {
            used += (size_t)snprintf(why + used, used < why_size ? why_size - used : 0,
                                     "\n  %s", refused);
            continue;
        }
        void *h = dlopen(real, RTLD_NOW | RTLD_LOCAL);
        if (!h) {
            const char *e = dlerror();
            used += (size_t)snprintf(why + used, used < why_size ? why_size - used : 0,
                                     "\n  %s", e ? e : path);
            continue;
        }
        const lava_video_module *vm = dlsym(h, LAVA_VIDEO_SYMBOL);
        if (!vm || vm->abi != LAVA_VIDEO_ABI) {
            used += (size_t)snprintf(why + used, used < why_size ? why_size - used : 0,
                                     "\n  %s: not a video module of this lavalamp", path);
            dlclose(h);
            continue;
        }
        char err[4096] = "";
        lava_video *v = vm->open(config, err, sizeof err);
        if (!v) {
            if (strncmp(err, "--", 2) == 0)   /* an option the screen cannot meet */
                snprintf(why, why_size, "%s", err);
            else if (config->foreign_window || config->foreign_root)
                snprintf(why, why_size, "cannot draw into the %s: %s",
                         config->foreign_root ? "root window" : "given window", err);
            else if (config->fullscreen || strcmp(name, "sdl") == 0)
                snprintf(why, why_size, "cannot open a window: %s (use --headless to render "
                         "without a display)", err);
            else
                snprintf(why, why_size, "cannot start headless rendering (%s): %s", name, err);
            dlclose(h);
            return -1;
        }
        a->video_handle = h;
        a->vm = vm;
        a->video = v;
        return 0;
    }
    return -2;
}

/* The display: SDL for every mode with a screen. Headless: OSMesa, then EGL (Mesa dropped
   OSMesa in 25.1 and keeps EGL); $LAVALAMP_HEADLESS_GL=osmesa or egl takes only that one.
   Each failure is said only if none works. */
static int open_display(lava_app *a, int headless, const lava_video_config *config)
{
    static char why[2][16384];
    if (!headless) {
        if (open_video(a, "sdl", config, why[0], sizeof why[0]) == 0)
            return 0;
        lava_app_error("%s", why[0]);
        return -1;
    }
    const char *names[2] = {"osmesa", "egl"};
    int count = 2;
    const char *only = getenv("LAVALAMP_HEADLESS_GL");
    if (only && only[0]) {
        if (strcmp(only, "osmesa") != 0 && strcmp(only, "egl") != 0) {
            lava_app_error("LAVALAMP_HEADLESS_GL=%.32s: expected osmesa or egl", only);
            return -1;
        }
        names[0] = only;
        count = 1;
    }
    for (int i = 0; i < count; i++)
        if (open_video(a, names[i], config, why[i], sizeof why[i]) == 0)
            return 0;
    for (int i = 0; i < count; i++)
        lava_app_error("%s", why[i]);
    return -1;
}

/* ---- Widget ------------------------------------------------------------------------------ */

/* Writes the widget's settings unless the file was broken when we started. */
void lava_app_widget_save(lava_app *a)
{
    if (a->opt->mode != LAVA_MODE_WIDGET || !a->ws_writable)
        return;
    char err[4096 + 256];
    if (lava_widget_save(a->ws_path, &a->ws, err, sizeof err) != 0) {
        lava_app_error("%s", err);
        a->ws_writable = 0;   /* said once; the lamp goes on */
    }
    a->ws_dirty = 0;
}

/* ---- Entry ------------------------------------------------------------------------------- */

/* A lamp on screen shows a new show each time it starts (two heads under xscreensaver are
   not twins); headless runs keep seed 1, the documented determinism. A seed a user can type
   back (--fps and --diagnostics print it): 1..999999, from the kernel's randomness, else
   from the clock and the process id. */
uint64_t lava_app_fresh_seed(void)
{
    uint64_t v = 0;
    FILE *f = fopen("/dev/urandom", "rb");
    if (!f || fread(&v, sizeof v, 1, f) != 1) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        v = (uint64_t)ts.tv_nsec * 2654435761u ^ (uint64_t)ts.tv_sec ^ (uint64_t)getpid() << 20;
    }
    if (f)
        fclose(f);
    return 1 + v % 999999;
}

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
            lava_app_error("$XSCREENSAVER_WINDOW=%s is not an X window id", env);
            return -1;
        }
        return 0;
    }
    *root = 1;
    return 0;
}

/* Widget: one per user (the lock), then widget.cfg; a broken one is reported and left alone
   (defaults are used and the file is never written over). */
static int widget_load(lava_app *a)
{
    lava_widget_defaults(&a->ws);
    if (lava_widget_path(a->ws_path, sizeof a->ws_path) != 0) {
        lava_app_error("widget: neither $XDG_CONFIG_HOME nor $HOME is set; settings will not "
                       "be kept");
        return 0;
    }
    char err[4096 + 256];
    a->ws_lock = lava_widget_lock(a->ws_path, err, sizeof err);
    if (a->ws_lock < 0) {
        lava_app_error("%s", err);
        return -1;
    }
    int rc = lava_widget_load(a->ws_path, &a->ws, err, sizeof err);
    if (rc < 0) {
        lava_app_error("%s", err);
        lava_app_error("widget: starting with the default settings; %s is left as it is",
                       a->ws_path);
        return 0;
    }
    a->ws_writable = 1;
    return 0;
}

static int start(lava_app *a)
{
    const lava_options *o = a->opt;
    int widget = o->mode == LAVA_MODE_WIDGET;
    lava_stepper_init(&a->stepper, LAVA_PHYSICS_STEP, LAVA_MAX_FRAME_TIME,
                      LAVA_MAX_STEPS_PER_FRAME);
    a->warm_start = o->start == LAVA_START_WARM ||
                    (o->start == LAVA_START_DEFAULT && o->mode != LAVA_MODE_HEADLESS);
    if (widget && widget_load(a) != 0)
        return 1;
    /* The command line wins over the widget's file; what the file names but cannot be
       had any more (a deleted theme, a removed backend) falls back to the defaults. */
    const char *kept_theme = widget && !o->theme && a->ws.theme[0] ? a->ws.theme : NULL;
    if (kept_theme) {
        char err[8192];
        if (lava_session_load_theme(&a->s, kept_theme, err, sizeof err) != 0) {
            lava_app_error("%s (widget: using the default theme)", err);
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
            lava_app_error("%s (widget: using the theme's backend)", err);
    }
    if (found != 0 && lava_plugin_find(name, o->backend_dir, &a->s.plugin, err, sizeof err) != 0) {
        lava_app_error("%s", err);
        /* Asked for by name: that backend or nothing. */
        if (o->backend || lava_app_fall_back_backend(a, name) != 0)
            return o->backend ? 2 : 1;
    } else {
        a->s.backend = &a->s.plugin.backend;
        int status = lava_app_create_sim(a);
        if (status != 0)
            return status;
    }
    lava_watch_file(&a->theme_watch, a->s.theme.path);

    a->surface_scale = 1.0;
    if (lava_session_ensure_surface(&a->s) != 0) {
        lava_app_error("out of memory");
        return 1;
    }
    if (o->stats) {
        if (strcmp(o->stats, "-") == 0) {
            a->stats = stdout;
        } else if (lava_file_same(o->stats, a->s.theme.path)) {
            lava_app_error("--stats %s: that is the theme being shown; not overwritten",
                           o->stats);
            return 1;
        } else {
            char why[4096 + 256];
            a->stats = lava_file_open_log(o->stats, why, sizeof why);
            if (!a->stats) {
                lava_app_error("--stats: %s", why);
                return 1;
            }
        }
        /* Whole lines only, even if the process is cut short (a lost X server ends it
           without flushing); and a soak can follow the file as it grows. */
        setvbuf(a->stats, NULL, _IOLBF, 0);
        lava_app_write_stats_header(a->stats);
    }
    if (o->mode == LAVA_MODE_HEADLESS) {
        /* A bad --output is found now, not after every frame has been rendered. */
        char first[4096 + 64], why[4096 + 256];
        const char *pattern = o->output ? o->output : LAVA_DEFAULT_OUTPUT;
        if (lava_cli_output_name(pattern, 1, first, sizeof first) == 0 &&
            lava_file_out_check(first, why, sizeof why) != 0) {
            lava_app_error("%s", why);
            return 1;
        }
    }

    /* Before the window opens, so that its first frame already shows the wax flowing. */
    lava_app_warm_up(a);

    int headless = o->mode == LAVA_MODE_HEADLESS;
    lava_video_config vc = {
        .width = o->width ? o->width : LAVA_DEFAULT_WIDTH,
        .height = o->height ? o->height : LAVA_DEFAULT_HEIGHT,
        .fit_screen = !o->width,
        .x = o->x, .y = o->y, .has_position = o->has_position,
        .fullscreen = o->mode == LAVA_MODE_FULLSCREEN,
        .resizable = o->mode == LAVA_MODE_WINDOW,
        .vsync = 1,
        .title = widget ? "lavalamp widget" : "lavalamp",
        .hide_pointer = o->saver,
        .cover_screen = o->mode == LAVA_MODE_FULLSCREEN,
        .monitor = o->monitor < 0 ? 0 : o->monitor,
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
        /* Its default size is for an ordinary screen: on a 2x one, twice that. */
        vc.scale_to_screen = !o->width && !a->ws.has_size;
        vc.borderless = 1;
        vc.desk_widget = 1;
        vc.drag_moves = 1;
        vc.see_through = 1;
        vc.on_top = a->on_top;
        /* What runs is what is kept: the command line's choices too. */
        lava_app_remember_theme(a);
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
    /* Fullscreen and the root window cover every monitor, a lamp each; a window someone
       gave us (xscreensaver's is one a monitor already) is drawn whole. */
    a->lamp_a_monitor = o->monitor < 0 && (o->mode == LAVA_MODE_FULLSCREEN || vc.foreign_root);
    if (o->raytrace) {
        /* The ray tracer draws on the CPU: no GL is opened, so it runs where none is. */
        a->width = vc.width;
        a->height = vc.height;
        a->screen_scale = 1;
    } else {
        if (open_display(a, headless, &vc) != 0)
            return 1;
        lava_app_start_monitor_lamps(a);
        a->vm->get_size(a->video, &a->width, &a->height);
        a->screen_scale = a->vm->screen_scale ? a->vm->screen_scale(a->video) : 1;
    }
    if (vc.scale_to_screen) {
        a->ws.width = a->width;
        a->ws.height = a->height;
    }
    a->look = o->look != LAVA_CLI_LOOK_AUTO ? (lava_look)o->look
              : !a->video || software_gl(a->vm->gl_info(a->video)) ? LAVA_LOOK_LIT
                                                                   : LAVA_LOOK_FULL;
    a->look_off = o->look_off;
    a->fullscreen = vc.fullscreen;
    a->visible = 1;
    a->diagnostics = o->diagnostics;
    lava_app_rebuild_lamp(a);
    if (o->diagnostics) {
        char look[64];
        if (o->raytrace)
            snprintf(look, sizeof look, "%s", LAVA_CLI_LOOK_RAYTRACE_NAME);
        else
            lava_cli_look_describe(a->look, a->look_off, look, sizeof look);
        fprintf(stderr, "lavalamp: theme %s (%s), backend %s (%s), quality %s, look %s, seed "
                "%llu, GL %s\n", a->s.theme.name, a->s.theme.path, a->s.backend->name,
                a->s.plugin.path, lava_app_quality_in_use(a), look,
                (unsigned long long)o->seed, a->video ? a->vm->gl_info(a->video) : "none");
    }
    return 0;
}

/* Ends the run; returns its status, made 1 by a failure only seen now. */
static int finish(lava_app *a, int status)
{
    lava_app_stop_monitor_lamps(a);
    /* What the widget ends with is what it starts with next time. */
    if (a->video)
        lava_app_widget_save(a);
    /* The video module stays mapped: GL drivers are not written to be unloaded (they keep
       threads and atexit handlers), and leak reports need their code to name it. */
    if (a->video)
        a->vm->close(a->video);
    lava_session_close(&a->s);
    lava_grid_view_free(&a->grid_view);
    lava_geometry_free(&a->wax_shown);
    lava_lamp_light_free(&a->lamp_light);
    lava_surface_fields_free(&a->trace_fields);
    lava_watch_close(&a->theme_watch);
    if (a->stats) {
        int failed = fflush(a->stats) != 0 || ferror(a->stats);
        int e = errno;
        if (a->stats != stdout && fclose(a->stats) != 0 && !failed) {
            failed = 1;
            e = errno;
        }
        if (failed || a->stats_error) {
            lava_app_error("--stats %s: cannot write: %s", a->opt->stats,
                           strerror(a->stats_error ? a->stats_error : e));
            status = status ? status : 1;
        }
    }
    if (a->restarts > 1)
        lava_app_error("the scene was restarted %lu times after non-finite values", a->restarts);
    return status;
}

/* --xscreensaver-add: the daemon runs "lavalamp" from its hack directory or PATH once
   installed; a build tree's program is named by its full path. */
static int xscreensaver_add(void)
{
    const char *home = getenv("HOME");
    if (!home || home[0] != '/') {
        lava_app_error("--xscreensaver-add: $HOME is not set");
        return 1;
    }
    char user_file[4096], command[4096] = "lavalamp";
    snprintf(user_file, sizeof user_file, "%s/.xscreensaver", home);
    if (lava_paths_in_build_tree()) {
        ssize_t n = readlink("/proc/self/exe", command, sizeof command - 1);
        command[n > 0 ? n : 0] = '\0';
        if (n <= 0)
            snprintf(command, sizeof command, "lavalamp");
    }
    static const char *const defaults[] = {"/etc/X11/app-defaults/XScreenSaver",
                                           "/usr/share/X11/app-defaults/XScreenSaver", NULL};
    char msg[8192];
    int rc = lava_xscreensaver_add(user_file, defaults, command, msg, sizeof msg);
    if (rc < 0) {
        lava_app_error("--xscreensaver-add: %s", msg);
        return 1;
    }
    printf("lavalamp: %s\n", msg);
    return fflush(stdout) == 0 ? 0 : 1;
}

/* What a listing printed reached its reader: 0, or 1 with a message (a full disk, a closed
   pipe) so that a script sees the failure. */
static int stdout_written(const char *program)
{
    if (fflush(stdout) == 0 && !ferror(stdout))
        return 0;
    fprintf(stderr, "%s: cannot write to standard output: %s\n", program, strerror(errno));
    return 1;
}

int lava_app_main(int argc, char **argv)
{
    const char *program = argc > 0 && argv[0] ? argv[0] : "lavalamp";
    const char *slash = strrchr(program, '/');
    program = slash ? slash + 1 : program;

    /* A closed standard descriptor would be handed to the next file opened, and messages
       would land in it (in a --stats CSV): each one closed is opened on /dev/null. */
    for (int fd = 0; fd <= 2; fd++)
        if (fcntl(fd, F_GETFD) == -1 && errno == EBADF &&
            open("/dev/null", fd == 0 ? O_RDONLY : O_WRONLY) < 0)
            return 1;
    /* A reader that went away is a write error, said and counted, not a silent death. */
    signal(SIGPIPE, SIG_IGN);

    static lava_options opt;
    static lava_app a;
    memset(&a, 0, sizeof a);
    lava_app_quit_signal = 0;
    char err[1024];
    if (lava_cli_parse(argc, argv, &opt, err, sizeof err) != 0) {
        fprintf(stderr, "%s: %s\n", program, err);
        lava_cli_usage(stderr, program);
        return 2;
    }
    if (opt.show_help) {
        lava_cli_help(stdout, program);
        return stdout_written(program);
    }
    if (opt.show_version) {
        printf("lavalamp %s (backend ABI %d.%d)\n", LAVA_VERSION, LAVA_ABI_MAJOR, LAVA_ABI_MINOR);
        return stdout_written(program);
    }
    char relative[256];
    if (lava_paths_first_relative(getenv("LAVALAMP_BACKEND_PATH"), relative, sizeof relative))
        lava_app_error("LAVALAMP_BACKEND_PATH: '%s' is not an absolute path; skipped (as is "
                       "every relative entry)", relative);

    if (opt.xscreensaver_add)
        return xscreensaver_add();
    if (opt.list_themes) {
        int n = lava_theme_list(print_theme, NULL);
        if (n == 0) {
            lava_app_error("no themes found");
            return 1;
        }
        return stdout_written(program);
    }
    if (opt.list_backends) {
        int status = list_backends(&opt);
        return stdout_written(program) ? 1 : status;
    }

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
    if (!opt.seed_given && opt.mode != LAVA_MODE_HEADLESS)
        opt.seed = lava_app_fresh_seed();
    a.opt = &opt;
    a.program = program;
    a.argc = argc;
    a.argv = argv;
    a.session_config = (lava_session_config){
        .backend_dir = opt.backend_dir,
        .quality = opt.quality,
        .sets = opt.sets,
        .set_count = opt.set_count,
        .count = opt.count,
        .amount = opt.amount,
        .seed = opt.seed,
        .warn = warn_user,
        .note = note_to_stderr,
        .user = &a,
    };
    lava_session_init(&a.s, &a.session_config);
    int status = start(&a);
    if (status == 0) {
        double t0 = lava_app_now_seconds();
        status = opt.mode == LAVA_MODE_HEADLESS ? lava_app_run_headless(&a)
                                                 : lava_app_run_window(&a);
        if (opt.fps)
            lava_app_print_fps(&a, lava_app_now_seconds() - t0);
    }
    return finish(&a, status);
}
