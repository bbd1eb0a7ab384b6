/* The program's main loops: headless frames into PNG files, and the window's loop with its
   frame budget and the worker that makes the next frame while this one is drawn. */
#include "app_private.h"

static int write_png(lava_app *a, const char *path, unsigned char *rgb)
{
    char err[4096 + 256];
    if (!a->opt->raytrace && a->vm->read_rgb(a->video, rgb, a->width, a->height) != 0) {
        lava_app_error("could not read the rendered image back");
        return -1;
    }
    if (lava_image_write_png(path, rgb, a->width, a->height, err, sizeof err) != 0) {
        lava_app_error("%s", err);
        return -1;
    }
    return 0;
}

/* A still that takes a while is written after each pass from the first that ends
   PROGRESSIVE_AFTER seconds in, so that it can be watched as it refines. */
#define PROGRESSIVE_AFTER 5.0

typedef struct progressive {
    lava_app *a;
    const char *path;
    unsigned char *rgb;
    double began;
    int samples;
} progressive;

static int write_pass(void *user, int samples_done, const float *linear)
{
    progressive *p = user;
    if (samples_done < p->samples && lava_app_now_seconds() - p->began > PROGRESSIVE_AFTER) {
        lava_trace_to_srgb(linear, p->a->width, p->a->height, p->rgb);
        (void)write_png(p->a, p->path, p->rgb);
    }
    return 0;
}

/* --look raytrace: every frame is made (the surface's kept levels and blends follow the
   frames, as the live looks' do), and the ones written are traced into rgb; a still (path
   not NULL) is written as it refines. */
static int trace_frame(lava_app *a, int written, const char *still, unsigned char *rgb)
{
    lava_demand demand;
    lava_app_frame_demand(a, &demand);
    demand.wants |= LAVA_WANT_SURFACE; /* the wax is traced even in the diagnostic view */
    a->s.fields = written ? &a->trace_fields : NULL;
    lava_app_make_frame(a, &demand, 1);
    a->s.fields = NULL;
    if (!written)
        return 0;
    lava_trace_scene ts = {
        .theme = &a->s.theme,
        .lamp = &a->s.lamp_geometry,
        .wax = &a->s.wax,
        .fields = a->s.frame.group_count ? &a->trace_fields : NULL,
        .table = 1,
    };
    memcpy(ts.view, a->camera.view, sizeof ts.view);
    memcpy(ts.projection, a->camera.projection, sizeof ts.projection);
    lava_trace_options to = {
        .width = a->width,
        .height = a->height,
        .samples = a->opt->samples ? a->opt->samples : LAVA_TRACE_DEFAULT_SAMPLES,
        .threads = a->opt->threads,
        .seed = a->opt->seed,
        .progress = 1,
    };
    float *linear = malloc((size_t)a->width * a->height * 3 * sizeof *linear);
    char err[256];
    if (!linear) {
        lava_app_error("out of memory for a %dx%d ray-traced image", a->width, a->height);
        return -1;
    }
    double began = lava_app_now_seconds();
    progressive pr = {a, still, rgb, began, to.samples};
    if (still) {
        to.pass = write_pass;
        to.pass_user = &pr;
    }
    struct timespec cpu0, cpu1;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu0);
    int status = lava_trace_render(&ts, &to, linear, err, sizeof err);
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &cpu1);
    if (status != 0)
        lava_app_error("%s", err);
    else
        lava_trace_to_srgb(linear, a->width, a->height, rgb);
    if (status == 0 && a->opt->fps)
        fprintf(stderr, "lavalamp: ray traced %dx%d at %d samples a pixel in %.2f s (%.2f s of "
                "CPU)\n", a->width, a->height, to.samples, lava_app_now_seconds() - began,
                (double)(cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * (double)(cpu1.tv_nsec - cpu0.tv_nsec));
    free(linear);
    return status;
}

int lava_app_run_headless(lava_app *a)
{
    const lava_options *o = a->opt;
    long frames = o->frames ? o->frames : 1;
    long written = 0;
    const char *pattern = o->output ? o->output : LAVA_DEFAULT_OUTPUT;
    int numbered = lava_cli_output_conversions(pattern) == 1;
    unsigned char *rgb = malloc((size_t)a->width * (size_t)a->height * 3);
    if (!rgb) {
        lava_app_error("out of memory for a %dx%d image", a->width, a->height);
        return 1;
    }
    double frame_sim = o->time_scale / o->rate;
    int status = 0;
    char name[4096 + 64] = "";
    for (long f = 1; f <= frames && !lava_app_quit_signal; f++) {
        double t0 = lava_app_now_seconds();
        lava_app_reload_theme_if_changed(a);
        /* Simulated time, not wall time, drives a headless run: steps are never dropped. */
        lava_app_run_steps(a, lava_stepper_advance_simulated(&a->stepper, frame_sim));
        /* A frame whose steps a signal cut short is not the frame asked for. */
        if (lava_app_quit_signal)
            break;
        int last = f == frames;
        const char *still = NULL;
        if (!numbered && last && lava_cli_output_name(pattern, f, name, sizeof name) == 0)
            still = name;
        if (o->raytrace ? trace_frame(a, numbered || last, still, rgb) != 0
                        : lava_app_draw_frame(a) != 0) {
            status = 1;
            break;
        }
        if (numbered || last) {
            if (lava_cli_output_name(pattern, f, name, sizeof name) != 0) {
                lava_app_error("--output %s: the file name for frame %ld is too long", pattern, f);
                status = 1;
                break;
            }
            if (write_png(a, name, rgb) != 0) {
                status = 1;
                break;
            }
            written = f;
        }
        lava_framestats_add(&a->frame_stats, lava_app_now_seconds() - t0);
    }
    free(rgb);
    int sig = lava_app_quit_signal;
    if (status == 0 && sig) {
        /* A script must tell done from interrupted: said, and the shell's status for a
           signal (128 + its number). */
        char done[4096 + 96] = "no image was written";
        if (numbered && written)
            snprintf(done, sizeof done, "frames up to %s were written", name);
        lava_app_error("interrupted by %s after %.2f of %.2f simulated seconds; %s",
                       sig == SIGTERM ? "SIGTERM" : sig == SIGINT ? "SIGINT" : sig == SIGHUP
                       ? "SIGHUP" : "a signal", a->s.sim_time, frames * frame_sim, done);
        return 128 + sig;
    }
    /* With --stats - the CSV has standard output to itself. */
    if (status == 0)
        fprintf(a->stats == stdout ? stderr : stdout,
                "lavalamp: wrote %s%s (%dx%d, %.2f simulated seconds)\n",
                numbered ? "frames up to " : "", name, a->width, a->height, a->s.sim_time);
    return status;
}

static void sleep_until(double deadline)
{
    double left = deadline - lava_app_now_seconds();
    if (left <= 0)
        return;
    struct timespec ts = {(time_t)left, (long)((left - floor(left)) * 1e9)};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR && !lava_app_quit_signal)
        ;
}

/* The worker's part of a pipelined frame: the physics and surface of the next frame. */
static void next_frame_job(void *arg)
{
    lava_app *a = arg;
    lava_app_run_steps(a, a->job_steps);
    lava_app_make_frame(a, &a->job_demand, 0);
    a->job_done_at = lava_app_now_seconds();
}

/* One window frame. With a worker, and nothing on screen that reads the backend's frame
   (diagnostics, the grid view), the worker steps and surfaces the next frame while this
   thread draws the one made last time: one frame later on screen, and on llvmpipe (which
   draws on the CPU) the surface no longer waits for the drawing or the drawing for it.
   The physics is the same either way; only when it is shown changes. Sets *work_done to when
   both this frame's drawing (up to present) and its physics and surface were done. */
int lava_app_pipeline_frame(lava_app *a, lava_worker *worker, int steps, double *work_done)
{
    /* Paused, a frame is drawn only when something in it changed: it must show that change
       now, not a frame later. */
    int pipelined = worker && !a->diagnostics && !a->show_grid && !a->paused;
    if (!pipelined || !a->wax_shown_valid || a->wax_shown_sim != a->s.sim ||
        a->wax_shown_lamp != a->s.lamp_serial) {
        /* Serial: this frame's state, made and drawn here. A pipelined frame next time
           starts from it. */
        lava_app_run_steps(a, steps);
        int status = lava_app_draw_frame(a);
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
    lava_app_frame_demand(a, &a->job_demand);
    lava_worker_start(worker, next_frame_job, a);
    int status = lava_app_show_frame(a, &a->wax_shown, a->wax_shown_cell_pixels, 0);
    lava_worker_wait(worker);
    *work_done = fmax(a->presented_at, a->job_done_at);
    lava_app_turn_square_on(a);
    lava_geometry swap = a->wax_shown;
    a->wax_shown = a->s.wax;
    a->s.wax = swap;
    a->wax_shown_cell_pixels = a->wax_cell_pixels;
    a->wax_shown_sim = a->s.sim;
    return status;
}

/* --fps: what the frame budget now does. A cell the user fixed (--set grid_cell, S/X) is not
   widened, so the line says so instead of a scale that is not applied. */
static void print_budget(const lava_app *a, const lava_budget *budget, double frame_period,
                         const char *knob, double knob_value)
{
    char cells[64];
    double fixed = a->s.values.host[LAVA_HOST_GRID_CELL];
    if (fixed > 0.0)
        snprintf(cells, sizeof cells, "fixed at %g cm", fixed);
    else
        snprintf(cells, sizeof cells, "x%.2f", lava_budget_surface_scale(budget));
    fprintf(stderr, "lavalamp: frame budget %.1f ms: level %d, surface cells %s",
            frame_period * 1000.0, budget->level, cells);
    if (knob)
        fprintf(stderr, ", least %s %g", knob, knob_value);
    fputc('\n', stderr);
}

static int window_loop(lava_app *a, lava_worker *worker)
{
    const lava_options *o = a->opt;
    double last = lava_app_now_seconds(), shown = last;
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
    while (!a->quit && !lava_app_quit_signal) {
        double t0 = lava_app_now_seconds();
        lava_app_handle_events(a);
        lava_app_check_monitor_lamps(a);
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
        /* A paused lamp shows the same frame until something in it changes: no frames drawn
           (tests/keys.sh measures its CPU). */
        if (a->visible && (!a->paused || lava_app_still_needs_frame(a))) {
            /* The budget widens the view-sized cell (a cell set with --set or S/X stays). */
            a->surface_scale = lava_budget_surface_scale(&budget);
            /* The work only: a swap waiting for the display's refresh is not an overrun. */
            double work_done;
            if (lava_app_pipeline_frame(a, worker, steps, &work_done) != 0)
                return 1;
            frames++;
            if (o->saver && a->saver_armed_at == 0.0)
                a->saver_armed_at = lava_app_now_seconds() + SAVER_SETTLE_SECONDS;
            double spent = lava_app_now_seconds() - t0;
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
                    print_budget(a, &budget, frame_period,
                                 substep_index >= 0 ? a->s.backend->params[substep_index].key
                                                    : NULL, substeps_now);
            }
            shown_frames++;
            if (t0 - shown >= 0.5) {
                snprintf(a->overlay, sizeof a->overlay, "%.1f FPS", shown_frames / (t0 - shown));
                shown = t0;
                shown_frames = 0;
            }
        }
        if (a->ws_dirty && t0 - a->ws_changed_at >= WIDGET_SAVE_DELAY)
            lava_app_widget_save(a);
        if (o->frames && frames >= o->frames)
            break;
        sleep_until(t0 + (a->visible ? frame_period : fmax(frame_period, HIDDEN_POLL_SECONDS)));
    }
    return 0;
}

/* A worker thread when one can be had; without one every frame is made and drawn here. */
int lava_app_run_window(lava_app *a)
{
    lava_worker *worker = lava_worker_create();
    int status = window_loop(a, worker);
    lava_worker_destroy(worker);
    return status;
}

void lava_app_print_fps(const lava_app *a, double seconds)
{
    const lava_framestats *s = &a->frame_stats;
    fprintf(stderr, "lavalamp: frames %lu  seconds %.2f  fps %.1f  frame time mean %.2f ms, "
            "99th percentile %.1f ms  seed %llu\n", s->frames, seconds,
            seconds > 0 ? s->frames / seconds : 0.0, lava_framestats_mean(s) * 1000.0,
            lava_framestats_quantile(s, 0.99) * 1000.0, (unsigned long long)a->opt->seed);
    /* Where a frame's drawing goes: the renderer's stages, then the present. */
    static const char *const stage_names[LAVA_STAGE_COUNT] = {LAVA_DRAW_STAGE_NAMES};
    double sums[LAVA_STAGE_COUNT];
    int timed = a->vm && a->video && a->vm->stage_times ? a->vm->stage_times(a->video, sums) : 0;
    if (timed <= 0)
        return;
    fprintf(stderr, "lavalamp: render stages, ms a frame over %d timed frames (each stage "
            "finished before the next):", timed);
    for (int i = 0; i < LAVA_STAGE_COUNT; i++)
        fprintf(stderr, "  %s %.2f", stage_names[i], sums[i] * 1000.0 / timed);
    fprintf(stderr, "  present %.2f\n",
            a->presents_timed ? a->present_sum * 1000.0 / a->presents_timed : 0.0);
}
