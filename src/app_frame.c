/* The program's frames: the lamp's view, the frame made from the session and drawn, and the
   simulation's time (steps, --stats lines, a restart after a non-finite value). */
#include "app_private.h"

void lava_app_rebuild_lamp(lava_app *a)
{
    if (lava_session_rebuild_lamp(&a->s) != 0)
        lava_app_error("out of memory building the lamp's geometry");
    float yaw = a->camera.yaw, pitch = a->camera.pitch;
    int keep_angles = a->s.lamp_serial > 1;
    lava_session_camera(&a->s, a->width, a->height, &a->camera);
    if (keep_angles)
        lava_camera_set_angles(&a->camera, yaw, pitch);
}

/* The part of the glass on screen and its projected height, for the frame's demand. */
static void view_demand(const lava_app *a, lava_demand *d)
{
    lava_session_view_demand(&a->s, &a->camera, a->width, a->height, a->opt->rate, d);
}

int lava_app_turn_square_on(lava_app *a)
{
    return lava_session_face_planar(&a->s, &a->camera, &a->planar_view);
}

/* The backend's frame and the wax for the current state of the simulation, into a->s.wax.
   may_turn_camera: a planar frame may turn the camera square-on here (only while no other
   thread reads the camera). */
void lava_app_make_frame(lava_app *a, lava_demand *demand, int may_turn_camera)
{
    lava_session_make_view_frame(&a->s, &a->camera, may_turn_camera ? &a->planar_view : NULL,
                                 a->width, a->height, a->opt->rate, demand, a->surface_scale);
    a->wax_cell_pixels = lava_session_cell_pixels(&a->s, demand, &a->camera, a->height);
}

void lava_app_frame_demand(const lava_app *a, lava_demand *demand)
{
    view_demand(a, demand);
    demand->wants = a->diagnostics ? LAVA_WANT_DIAGNOSTICS : LAVA_WANT_SURFACE;
    if (a->show_grid)
        demand->wants |= LAVA_WANT_SURFACE;
}

/* What the R view's colours mean: the conventions of include/lavalamp/kit.h, which every
   backend's diagnostics follow. Lines of at most 24 characters: the text is drawn twice its
   size from 400 px up, so a 400 px wide window holds that many. */
static const char diagnostics_legend[] =
    "wax: blue cold, red hot\n"
    "bonds: grey to orange\n"
    "white: a blob's frame\n"
    "box: bounds, red=contact";

#define STAGE_TIMING_EVERY 16   /* frames shown per frame whose stages --fps times */

/* The text in the corner of a shown lamp: the --fps counter, what a key just changed, the
   R view's legend; none in a headless image. */
static const char *overlay_lines(lava_app *a)
{
    if (a->opt->mode == LAVA_MODE_HEADLESS)
        return NULL;
    size_t used = 0, n = sizeof a->overlay_lines;
    a->overlay_lines[0] = '\0';
    const char *parts[3] = {
        a->opt->fps ? a->overlay : NULL,
        lava_app_now_seconds() < a->notice_until ? a->notice : NULL,
        a->diagnostics ? diagnostics_legend : NULL,
    };
    for (int i = 0; i < 3; i++) {
        if (!parts[i] || !parts[i][0] || used >= n)
            continue;
        used += (size_t)snprintf(a->overlay_lines + used, n - used, "%s%s", used ? "\n" : "",
                                 parts[i]);
    }
    return a->overlay_lines[0] ? a->overlay_lines : NULL;
}

int lava_app_still_needs_frame(lava_app *a)
{
    if (a->redraw || a->held[0] || a->held[1] || a->held[2] || a->held[3] ||
        a->s.sim != a->sim_shown || a->s.lamp_serial != a->lamp_shown)
        return 1;
    const char *text = a->menu_open ? a->menu : overlay_lines(a);
    return strcmp(text ? text : "", a->overlay_shown) != 0;
}

/* Draws and presents `wax` in the lamp. with_frame: the backend's diagnostics and the grid
   view come from a->s.frame, which must then be the frame `wax` was built from. */
int lava_app_show_frame(lava_app *a, const lava_geometry *wax, float wax_cell_pixels,
                        int with_frame)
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
    lava_session_scene_look(&a->s, a->look, &a->lamp_light, &s);
    s.effects_off = a->look_off;
    if (with_frame) {
        s.points = a->s.frame.points;
        s.point_count = a->s.frame.point_count;
        s.boxes = a->s.frame.boxes;
        s.box_count = a->s.frame.box_count;
    }
    s.lines = lines;
    s.line_count = line_count;
    s.overlay_text = a->menu_open ? a->menu : overlay_lines(a);
    snprintf(a->overlay_shown, sizeof a->overlay_shown, "%s", s.overlay_text ? s.overlay_text : "");
    a->redraw = 0;
    a->sim_shown = a->s.sim;
    a->lamp_shown = a->s.lamp_serial;
    if (a->menu_open) {
        /* Readable at a glance, over the glass's middle, not lost on the lamp's cap. */
        s.overlay_panel = 1;
        s.overlay_scale = MENU_TEXT_SCALE * a->screen_scale;
    }
    /* --fps times the render's stages on a frame in STAGE_TIMING_EVERY (the timing holds up
       the frame it times), not the first, whose lamp is drawn anew. */
    int timed = a->opt->fps && a->vm->time_next_frame &&
                a->frames_shown++ % STAGE_TIMING_EVERY == STAGE_TIMING_EVERY / 2;
    if (timed)
        a->vm->time_next_frame(a->video);
    char err[4096];
    if (a->vm->draw(a->video, &s, err, sizeof err) != 0) {
        lava_app_error("rendering failed: %s", err);
        return -1;
    }
    a->presented_at = lava_app_now_seconds();
    a->vm->present(a->video);
    if (timed) {
        a->present_sum += lava_app_now_seconds() - a->presented_at;
        a->presents_timed++;
    }
    return 0;
}

/* One frame made and shown on this thread. */
int lava_app_draw_frame(lava_app *a)
{
    lava_demand demand;
    lava_app_frame_demand(a, &demand);
    lava_app_make_frame(a, &demand, 1);
    return lava_app_show_frame(a, &a->s.wax, a->wax_cell_pixels, 1);
}

void lava_app_write_stats_header(FILE *f)
{
    fprintf(f, "time,blobs,splits,merges,collisions,wax_centre_height,pool_fraction,"
               "highest_wax,mean_speed,mean_temperature,outside_glass,non_finite,pool_dome,substeps\n");
}

static void write_stats_line(lava_app *a)
{
    lava_stats st;
    lava_session_stats(&a->s, &st);
    fprintf(a->stats, "%.3f,%u,%llu,%llu,%llu,%.4f,%.4f,%.4f,%.4f,%.4f,%llu,%llu,%.4f,%llu\n",
            a->s.sim_time, st.blob_count, (unsigned long long)st.splits,
            (unsigned long long)st.merges, (unsigned long long)st.collisions,
            st.wax_centre_height, st.pool_fraction, st.highest_wax, st.mean_speed,
            st.mean_temperature, (unsigned long long)st.outside_glass,
            (unsigned long long)st.non_finite, st.pool_dome, (unsigned long long)st.substeps);
    if (ferror(a->stats) && !a->stats_error)
        a->stats_error = errno ? errno : EIO;
}

/* What the backend's own count says (a backend without get_stats cannot be asked). */
static int sim_is_finite(const lava_app *a)
{
    lava_stats st;
    if (lava_session_stats(&a->s, &st) != 0)
        return 1;
    return st.non_finite == 0 && isfinite(st.wax_centre_height) && isfinite(st.highest_wax) &&
           isfinite(st.mean_speed) && isfinite(st.mean_temperature);
}

/* A screensaver must not die of a NaN: the scene starts again from its seed, with the same
   lamp and parameters. The host's clock (and --stats) runs on. */
static void restart_if_non_finite(lava_app *a)
{
    if (a->restart_failed || sim_is_finite(a))
        return;
    if (a->restarts == 0)
        lava_app_error("backend '%s' produced a non-finite value after %.2f simulated seconds; "
                       "restarting the scene from seed %llu (further restarts are only counted)",
                       a->s.backend->name, a->s.sim_time, (unsigned long long)a->opt->seed);
    char err[8192];
    lava_sim *fresh = lava_session_new_sim(&a->s, err, sizeof err);
    if (!fresh) {
        lava_app_error("backend '%s' could not restart: %s; the lamp goes on as it is",
                       a->s.backend->name, err[0] ? err : "(no reason given)");
        a->restart_failed = 1;
        return;
    }
    a->s.backend->destroy(a->s.sim);
    a->s.sim = fresh;
    a->restarts++;
}

void lava_app_run_steps(lava_app *a, int steps)
{
    for (int i = 0; i < steps && !lava_app_quit_signal; i++) {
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

/* A warm start runs a fresh simulation ahead until its highest wax is this far up the glass
   (the first rise on its way: the default lamp gets there after 13 simulated seconds), at
   most WARM_MAX_SIMULATED, and on a display for at most WARM_MAX_WALL of the machine's
   time, so a slow level on a slow machine starts less warm rather than later. Checked every
   quarter of a simulated second. */
#define WARM_HEIGHT_FRACTION 0.6
#define WARM_MAX_SIMULATED 60.0
#define WARM_MAX_WALL 1.0
#define WARM_CHECK_SECONDS 0.25

void lava_app_warm_up(lava_app *a)
{
    if (!a->warm_start || !a->s.sim)
        return;
    double began = lava_app_now_seconds();
    double from = a->s.sim_time;
    double top = WARM_HEIGHT_FRACTION * a->s.lamp.bottle.height;
    int chunk = (int)lround(WARM_CHECK_SECONDS / a->stepper.step);
    /* Headless, nobody waits for the first frame, and the run stays the same for a seed. */
    double wall_cap = a->opt->mode == LAVA_MODE_HEADLESS ? INFINITY : WARM_MAX_WALL;
    int cut_short = 0;
    while (!lava_app_quit_signal && a->s.sim_time - from < WARM_MAX_SIMULATED) {
        lava_stats st;
        if (lava_session_stats(&a->s, &st) == 0 && st.highest_wax >= top)
            break;
        if (lava_app_now_seconds() - began >= wall_cap) {
            cut_short = 1;
            break;
        }
        lava_app_run_steps(a, chunk);
    }
    if (a->opt->fps || a->opt->diagnostics)
        fprintf(stderr, "lavalamp: warm start: %.2f simulated seconds run ahead in %.2f s%s\n",
                a->s.sim_time - from, lava_app_now_seconds() - began,
                cut_short ? " (cut short: this level costs more than a second to warm)" : "");
}
