/* One running lamp (session.h): loading, parameters, the simulation, and the frame the program,
   the benchmark and the tests all draw, so the frame that is measured is the frame that ships. */
#include "session.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "geometry.h"
#include "lavalamp/error.h"

void lava_session_init(lava_session *s, const lava_session_config *config)
{
    memset(s, 0, sizeof *s);
    if (config)
        s->config = *config;
}

int lava_session_load_theme(lava_session *s, const char *name_or_path, char *err, size_t n)
{
    char path[4096];
    if (lava_theme_find(name_or_path, path, sizeof path, err, n) != 0 ||
        lava_theme_load(path, &s->theme, err, n, s->config.warn, s->config.user) != 0)
        return -1;
    return 0;
}

/* Ends the simulation and unloads its backend (nothing loaded is fine). */
static void end_backend(lava_session *s)
{
    if (s->sim && s->backend)
        s->backend->destroy(s->sim);
    s->sim = NULL;
    if (s->plugin.handle)
        lava_plugin_close(&s->plugin);
    s->backend = NULL;
}

int lava_session_load_backend(lava_session *s, const char *name, char *err, size_t n)
{
    end_backend(s);
    if (lava_plugin_find(name, s->config.backend_dir, &s->plugin, err, n) != 0)
        return -1;
    s->backend = &s->plugin.backend;
    return 0;
}

lava_sim *lava_session_new_sim(const lava_session *s, char *err, size_t n)
{
    lava_create_info info = {
        .struct_size = sizeof info,
        .lamp = &s->lamp,
        .params = s->values.backend,
        .seed = s->config.seed,
    };
    err[0] = '\0';
    return s->backend->create(&info, err, n);
}

/* --amount: the resolved amount of wax (the level's, or the theme's) times the factor, so one
   setting means the same for every backend; an explicit --set of that parameter wins. */
static void scale_amount(lava_session *s, const lava_setting *sets, int set_count)
{
    const lava_session_config *c = &s->config;
    if (c->amount <= 0.0)
        return;
    int i = lava_params_role_index(s->backend, LAVA_ROLE_AMOUNT);
    char msg[256];
    if (i < 0) {
        snprintf(msg, sizeof msg, "--amount: backend '%s' has no amount of wax to scale; "
                 "ignored", s->backend->name);
        if (c->warn)
            c->warn(c->user, msg);
        return;
    }
    const lava_param_desc *p = &s->backend->params[i];
    for (int k = 0; k < set_count; k++)
        if (!sets[k].by_role && strcmp(sets[k].key, p->key) == 0)
            return;
    double want = round(s->values.backend[i] * c->amount);
    double v = fmin(p->max, fmax(p->min, want));
    if (v != want && c->warn) {
        snprintf(msg, sizeof msg, "--amount %g: %s %.0f is outside %s's %.0f..%.0f; using %.0f",
                 c->amount, p->key, want, s->backend->name, p->min, p->max, v);
        c->warn(c->user, msg);
    }
    s->values.backend[i] = v;
}

void lava_session_make_lamp(lava_session *s)
{
    lava_theme_lamp(&s->theme, &s->lamp);
    double room = s->values.host[LAVA_HOST_ROOM_TEMPERATURE];
    if (room > 0.0)
        s->lamp.room_temperature = room;
}

int lava_session_start(lava_session *s, char *err, size_t n)
{
    const lava_session_config *c = &s->config;
    /* --count first, so an explicit --set of the same parameter wins. */
    lava_setting sets[LAVA_CLI_MAX_SETS + 1];
    int count = 0;
    if (c->count > 0) {
        memset(&sets[0], 0, sizeof sets[0]);
        sets[0].by_role = 1;
        sets[0].role = LAVA_ROLE_AMOUNT;
        sets[0].clamp = 1;
        snprintf(sets[0].value, sizeof sets[0].value, "%ld", c->count);
        snprintf(sets[0].origin, sizeof sets[0].origin, "--count %ld", c->count);
        count = 1;
    }
    int set_count = c->set_count < LAVA_CLI_MAX_SETS ? c->set_count : LAVA_CLI_MAX_SETS;
    if (set_count > 0)
        memcpy(sets + count, c->sets, (size_t)set_count * sizeof sets[0]);
    int r = lava_params_resolve_quality(s->backend, c->quality, &s->theme, sets,
                                        count + set_count, &s->values, err, n, c->warn,
                                        c->user);
    if (r != 0)
        return r == -2 ? 2 : 1;
    scale_amount(s, c->sets, set_count);
    lava_session_make_lamp(s);
    char why[8192];
    s->sim = lava_session_new_sim(s, why, sizeof why);
    if (!s->sim) {
        lava_fail(err, n, "backend '%s' could not start: %s", s->backend->name,
                  why[0] ? why : "(no reason given)");
        return 1;
    }
    s->sim_time = 0.0;
    return 0;
}

int lava_session_ensure_surface(lava_session *s)
{
    if (!s->surface)
        s->surface = lava_surface_create();
    return s->surface ? 0 : -1;
}

int lava_session_rebuild_lamp(lava_session *s)
{
    s->lamp_serial++;
    return lava_lathe_build_lamp(&s->theme, &s->lamp_geometry);
}

int lava_session_open(lava_session *s, const lava_session_config *config, const char *theme,
                      const char *backend, char *err, size_t n)
{
    lava_session_init(s, config);
    int status = 1;
    if (lava_session_load_theme(s, theme, err, n) == 0 &&
        lava_session_load_backend(s, backend ? backend : s->theme.backend, err, n) == 0)
        status = lava_session_start(s, err, n);
    if (status == 0 &&
        (lava_session_ensure_surface(s) != 0 || lava_session_rebuild_lamp(s) != 0)) {
        lava_fail(err, n, "out of memory");
        status = 1;
    }
    if (status != 0)
        lava_session_close(s);
    return status;
}

void lava_session_close(lava_session *s)
{
    end_backend(s);
    lava_surface_destroy(s->surface);
    s->surface = NULL;
    lava_geometry_free(&s->wax);
    lava_lathe_free(&s->lamp_geometry);
}

void lava_session_step(lava_session *s, double dt)
{
    s->backend->step(s->sim, dt);
    s->sim_time += dt;
}

int lava_session_stats(const lava_session *s, lava_stats *stats)
{
    memset(stats, 0, sizeof *stats);
    stats->struct_size = sizeof *stats;
    if (!s->backend->get_stats)
        return -1;
    s->backend->get_stats(s->sim, stats);
    return 0;
}

void lava_session_camera(const lava_session *s, int width, int height, lava_camera *cam)
{
    double bottom, top, radius;
    lava_lathe_bounds(&s->theme, &bottom, &top, &radius);
    lava_camera_init(cam, (float)bottom, (float)top, (float)radius, width, height);
}

void lava_session_view_demand(const lava_session *s, const lava_camera *cam, int width,
                              int height, double rate, lava_demand *d)
{
    const double h = s->theme.bottle.height;
    float lo = INFINITY, hi = -INFINITY, top_px = 0, bottom_px = 0;
    enum { SAMPLES = 33 };
    for (int i = 0; i < SAMPLES; i++) {
        float y = (float)(h * i / (SAMPLES - 1));
        float p[3] = {0.0f, y, 0.0f}, px, py;
        if (lava_camera_project(cam, p, width, height, &px, &py) != 0)
            continue;
        if (i == 0)
            bottom_px = py;
        if (i == SAMPLES - 1)
            top_px = py;
        if (py >= 0 && py <= height && px >= 0 && px <= width) {
            lo = fminf(lo, y);
            hi = fmaxf(hi, y);
        }
    }
    d->struct_size = sizeof *d;
    d->viewport_width = width;
    d->viewport_height = height;
    d->bottle_pixels = fabs((double)bottom_px - (double)top_px);
    /* A margin of a few cm, so wax just off screen but reaching into it is still drawn. */
    d->visible_y0 = lo <= hi ? lo - 3.0 : 0.0;
    d->visible_y1 = lo <= hi ? hi + 3.0 : h;
    d->frame_budget = 1.0 / rate;
}

/* A blob's field reaches past its balls, so wax lying against the glass would be surfaced
   through it (and show untinted, outside the liquid). Wax cannot pass the glass: vertices
   beyond it are moved onto it, just inside, and the blob is drawn pressed flat there. */
static void press_against_glass(lava_geometry *wax, uint32_t first_vertex, const lava_bottle *b)
{
    const float inset = 0.02f; /* cm, clear of the liquid's surface */
    for (uint32_t v = first_vertex; v < wax->vertex_count; v++) {
        float *p = wax->vertices[v].position;
        if (p[1] < inset)
            p[1] = inset;
        if (p[1] > (float)b->height - inset)
            p[1] = (float)b->height - inset;
        float r = (float)lava_bottle_radius(b, p[1]) - inset;
        float rho2 = p[0] * p[0] + p[2] * p[2];
        if (rho2 > r * r && rho2 > 0.0f) {
            float k = r > 0.0f ? r / sqrtf(rho2) : 0.0f;
            p[0] *= k;
            p[2] *= k;
        }
    }
}

/* The backend's own meshes, copied into out in order (malformed ones skipped). */
static void copy_meshes(const lava_frame *frame, lava_geometry *out)
{
    for (uint32_t i = 0; i < frame->mesh_count; i++) {
        const lava_mesh *m = &frame->meshes[i];
        if (m->index_count % 3 || lava_geometry_reserve(out, m->vertex_count,
                                                         m->index_count) != 0)
            continue;
        uint32_t base = out->vertex_count;
        for (uint32_t v = 0; v < m->vertex_count; v++)
            lava_geometry_push_vertex(out, m->vertices[v].position, m->vertices[v].normal,
                                      m->vertices[v].temperature);
        for (uint32_t t = 0; t + 2 < m->index_count; t += 3) {
            uint32_t i0 = m->indices[t], i1 = m->indices[t + 1], i2 = m->indices[t + 2];
            if (i0 < m->vertex_count && i1 < m->vertex_count && i2 < m->vertex_count)
                lava_geometry_push_triangle(out, base + i0, base + i1, base + i2);
        }
    }
}

static void note(const lava_session *s, const char *message)
{
    if (s->config.note)
        s->config.note(s->config.user, message);
}

/* Each kind of clamp or cap is said once per session, not once per frame. */
static void note_surface(lava_session *s, const lava_surface_options *so,
                         const lava_surface_report *report)
{
    uint32_t fresh = report->flags & ~s->surface_said;
    char msg[256];
    if (fresh & LAVA_SURFACE_CELL_CLAMPED) {
        snprintf(msg, sizeof msg, "grid_cell %g cm is outside the surface's %g..%g cm; using "
                 "%g cm", so->cell_size, so->min_cell, so->max_cell, report->cell_size);
        note(s, msg);
    }
    if (fresh & (LAVA_SURFACE_CAP_CELLS | LAVA_SURFACE_CAP_TRIANGLES)) {
        snprintf(msg, sizeof msg, "the surface reached its %s cap at grid_cell %g cm; parts of "
                 "the wax are not drawn (use a larger grid_cell)",
                 fresh & LAVA_SURFACE_CAP_CELLS ? "cell" : "triangle", report->cell_size);
        note(s, msg);
    }
    if (fresh & LAVA_SURFACE_OUT_OF_MEMORY)
        note(s, "out of memory for the surface; parts of the wax are not drawn");
    s->surface_said |= report->flags;
}

double lava_session_wax_support(double ball_radius, double wax_volume)
{
    double scale = LAVA_SESSION_WAX_SUPPORT;
    if (ball_radius > 0.0 && wax_volume > 0.0)
        scale = fmax(scale, LAVA_SESSION_WAX_SCALE * cbrt(wax_volume) / ball_radius);
    return fmin(scale, LAVA_SURFACE_MAX_SUPPORT_SCALE);
}

/* The options of this view's frames: the level's grid_cell, or the view's cell widened by
   surface_scale; the iso level; the visible y range; the blend at the session's time;
   appended behind the backend's meshes. */
static void surface_options(const lava_session *s, const lava_demand *demand,
                            double surface_scale, lava_surface_options *so)
{
    *so = lava_surface_options_default();
    double cell = s->values.host[LAVA_HOST_GRID_CELL];
    /* A planar backend's wax, swept round, is smooth and as coarse as its bodies: wider
       cells draw it the same for less (docs/ARCHITECTURE.md, "2D backends"). */
    double planar = (s->frame.flags & LAVA_FRAME_PLANAR) ? LAVA_SESSION_PLANAR_CELL_SCALE : 1.0;
    so->cell_size = cell > 0.0 ? cell
                               : lava_surface_cell_for_view(s->theme.bottle.height,
                                                            demand->bottle_pixels,
                                                            LAVA_SURFACE_PIXELS_PER_CELL *
                                                            surface_scale * planar);
    so->threshold = s->values.host[LAVA_HOST_ISO_THRESHOLD];
    so->y_min = demand->visible_y0;
    so->y_max = demand->visible_y1;
    /* A blob joining or leaving another (the pool) grows or pinches its neck over 0.4
       simulated seconds instead of in one frame; the surface follows blob_ids across frames. */
    so->blend_time = 0.4;
    so->time = s->sim_time;
    /* Meshes from the backend come first in the list; the surface appends after them. */
    so->append = 1;
    so->fields = s->fields;
    /* Wax as smooth as the wax and as big as it: every ball of a frame stands for an equal
       share of the lamp's wax (a planar backend's once swept round: lava_session_wax_into
       counts the swept balls). */
    uint32_t balls = 0;
    double radius = 0.0;
    for (uint32_t g = 0; g < s->frame.group_count; g++) {
        balls += s->frame.groups[g].ball_count;
        if (s->frame.groups[g].ball_count && radius == 0.0)
            radius = s->frame.groups[g].balls[0].radius;
    }
    if (balls > 0 && s->lamp.wax_volume > 0.0) {
        so->support_scale = lava_session_wax_support(radius, s->lamp.wax_volume);
        so->ball_volume = s->lamp.wax_volume / balls;
        if (s->frame.flags & LAVA_FRAME_PLANAR)
            so->cells_per_radius = LAVA_SESSION_PLANAR_CELLS_PER_RADIUS;
    }
}

uint32_t lava_session_wax_into(const lava_session *s, lava_surface *surface,
                               const lava_demand *demand, double surface_scale, int blend,
                               lava_geometry *out, lava_surface_options *so,
                               lava_surface_report *report)
{
    lava_geometry_clear(out);
    copy_meshes(&s->frame, out);
    uint32_t surface_first = out->index_count, first_vertex = out->vertex_count;
    surface_options(s, demand, surface_scale, so);
    if (!blend)
        so->blend_time = 0.0;
    memset(report, 0, sizeof *report);
    if (s->frame.group_count == 0 || !surface)
        return surface_first;
    /* A planar backend's wax is drawn round, not as a relief in its plane. */
    const lava_metaball_group *groups = s->frame.groups;
    if ((s->frame.flags & LAVA_FRAME_PLANAR) &&
        lava_surface_sweep_planar(surface, s->frame.groups, s->frame.group_count,
                                  so->support_scale, &groups) == 0 &&
        so->ball_volume > 0.0) {
        uint32_t swept = 0;
        for (uint32_t g = 0; g < s->frame.group_count; g++)
            swept += groups[g].ball_count;
        so->ball_volume = s->lamp.wax_volume / swept;
    }
    lava_surface_build(surface, groups, s->frame.group_count, so, out, report);
    press_against_glass(out, first_vertex, &s->lamp.bottle);
    return surface_first;
}

static void build_wax(lava_session *s, const lava_demand *demand, double surface_scale)
{
    lava_surface_options so;
    lava_surface_report report;
    s->surface_first = lava_session_wax_into(s, s->surface, demand, surface_scale, 1, &s->wax,
                                             &so, &report);
    if (s->frame.group_count == 0 || !s->surface)
        return;
    s->surface_cell = report.cell_size;
    note_surface(s, &so, &report);
}

void lava_session_fill_frame(lava_session *s, const lava_demand *demand)
{
    memset(&s->frame, 0, sizeof s->frame);
    s->frame.struct_size = sizeof s->frame;
    s->backend->fill_frame(s->sim, demand, &s->frame);
}


int lava_session_face_planar(const lava_session *s, lava_camera *cam, int *planar_view)
{
    int planar = (s->frame.flags & LAVA_FRAME_PLANAR) != 0, turned = 0;
    if (planar && !*planar_view) {
        lava_camera_set_angles(cam, 0.0f, 0.0f);
        turned = 1;
    }
    *planar_view = planar;
    return turned;
}

void lava_session_make_view_frame(lava_session *s, lava_camera *cam, int *planar_view,
                                  int width, int height, double rate, lava_demand *demand,
                                  double surface_scale)
{
    lava_session_fill_frame(s, demand);
    if (planar_view && lava_session_face_planar(s, cam, planar_view))
        lava_session_view_demand(s, cam, width, height, rate, demand);
    build_wax(s, demand, surface_scale);
}

float lava_session_cell_pixels(const lava_session *s, const lava_demand *demand,
                               const lava_camera *cam, int height)
{
    if (s->frame.group_count == 0 || s->frame.mesh_count != 0 || s->theme.bottle.height <= 0.0)
        return 0.0f;
    /* Pixels per cm on screen: along the bottle's axis, or across the view at the camera's
       target, whichever is more (seen from high above, the axis is short on screen while the
       wax's cells across it are not). */
    double along_axis = demand->bottle_pixels / s->theme.bottle.height;
    double across = cam->distance > 0.0f && cam->fov_y > 0.0f
                        ? height / (2.0 * cam->distance * tan(0.5 * cam->fov_y))
                        : 0.0;
    return (float)(s->surface_cell * fmax(along_axis, across));
}

void lava_session_scene(const lava_session *s, const lava_camera *cam, const lava_geometry *wax,
                        float wax_cell_pixels, lava_scene *scene)
{
    const lava_theme *t = &s->theme;
    *scene = (lava_scene){
        .lamp_serial = s->lamp_serial,
        .base = &s->lamp_geometry.base,
        .cap = &s->lamp_geometry.cap,
        .glass = &s->lamp_geometry.glass,
        .liquid = &s->lamp_geometry.liquid,
        .coil = &s->lamp_geometry.coil,
        .table_y = (float)-lava_theme_base_height(t),
        .table_radius = (float)(t->bottle.height * 3.0),
        .wax = t->wax, .wax_hot = t->wax_hot, .liquid_colour = t->liquid,
        .glass_colour = t->glass, .base_colour = t->base_colour, .cap_colour = t->cap_colour,
        .coil_colour = t->coil_colour,
        .background = t->background, .light = t->light,
        .light_position = {0.0f, (float)(-0.25 * lava_theme_base_height(t)), 0.0f},
        .light_power = (float)fmin(1.0, t->bulb_power / 40.0),
        .glass_opacity = (float)t->glass_opacity,
        .liquid_opacity = (float)t->liquid_opacity,
        .bottle = t->bottle,
        .liquid_index = (float)t->liquid_index,
        .wax_mesh = wax,
        .wax_cell_pixels = wax_cell_pixels,
    };
    memcpy(scene->view, cam->view, sizeof scene->view);
    memcpy(scene->projection, cam->projection, sizeof scene->projection);
    memcpy(scene->eye, cam->eye, sizeof scene->eye);
}

void lava_session_scene_look(const lava_session *s, lava_look look, lava_lamp_light *light,
                             lava_scene *scene)
{
    scene->look = look;
    scene->lamp_light = NULL;
    if (look < LAVA_LOOK_LIT)
        return;
    /* Out of memory leaves the bare bulb's light: the lamp is drawn all the same. */
    (void)lava_lamp_light_build(light, scene->wax_mesh, &s->theme.bottle, scene->light_position,
                                s->theme.wax_light_depth);
    scene->lamp_light = light;
}
