/* Stability at the extremes (issue 7), for every backend in the build: wall-clock frames from
   1e-6 s to 10 s through the host's stepper, counts 1, 2 and 20000, all wax starting at one
   point, bond strength 0 and 1e6, split distance 0 and beyond the bottle, heat 0 and 1e6, a
   glass pinched to 5% of its width, and surface cells far too small and far too large. After
   each: nothing non-finite in stats or frames, no wax outside the glass, kinetic energy per
   unit mass under KE_BOUND, and whatever was refused or clamped said so (a refused value by
   the host, naming its range; a backend's own clamps on stderr, naming the backend; the
   surface's through its report and the program's message). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dirent.h>
#include <fcntl.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "app.h"
#include "params.h"
#include "plugin.h"
#include "stepper.h"
#include "surface.h"
#include "theme.h"

#define BACKENDS LAVA_TEST_BUILD_DIR "/backends"
#define ASTRO LAVA_SOURCE_DIR "/themes/astro.cfg"
#define PINCHED LAVA_SOURCE_DIR "/tests/data/themes/pinched.cfg"

/* Kinetic energy per unit mass, cm^2/s^2: 1/2 (60 cm/s)^2. Lava moves at a few cm/s; the
   fastest a backend lets anything go is well under this, so more means an explosion. Checked
   against the stats' mass-weighted mean speed and against every ball's and vertex's
   displacement over one physics step (check_motion). */
#define SPEED_BOUND 60.0
#define KE_BOUND (0.5 * SPEED_BOUND * SPEED_BOUND)
/* Float positions and the ball's own radius aside, wax sits inside the glass. */
#define GLASS_TOLERANCE 1e-3

/* ---- What a case sets, by role: each backend names the same knob its own way -------------- */

typedef enum role {
    ROLE_NONE = 0,
    ROLE_COUNT,   /* how many pieces of wax */
    ROLE_BOND,    /* what holds wax together */
    ROLE_SPLIT,   /* how far a bond stretches before it breaks */
    ROLE_HEAT,    /* the bulb's heating scale */
    ROLE_SPREAD   /* how spread out the wax starts (0: all at one point) */
} role;

static const char *const role_keys[][4] = {
    [ROLE_NONE] = {NULL},
    [ROLE_COUNT] = {"particles", "bodies", "blob_count", NULL},
    [ROLE_BOND] = {"bond_strength", "cohesion", "edge_stiffness", NULL},
    [ROLE_SPLIT] = {"split_distance", NULL},
    [ROLE_HEAT] = {"heat", NULL},
    [ROLE_SPREAD] = {"start_spread", NULL},
};

/* A backend may lack a role by design (mesh blobs never split: docs/backend-mesh.md) or
   because the knob is still missing: the issue asks every backend to start wax at one point. */
static const char *const role_missing[] = {
    [ROLE_SPLIT] = NULL,
    [ROLE_SPREAD] = "has no start_spread parameter (issue 7: all wax starting at one point)",
};

typedef struct setting { role role; double value; } setting;

typedef struct extreme_case {
    const char *name;
    setting set[3];
    double wall_frame;   /* wall seconds per frame through the stepper, or ... */
    double direct_dt;    /* ... > 0: step() called directly with this dt (the ABI's range) */
    double seconds;      /* simulated seconds to run */
    const char *theme;   /* NULL: astro */
} extreme_case;

#define FRAME (1.0 / 30.0)
static const extreme_case cases[] = {
    {"frame 1e-6 s", {{0}}, 1e-6, 0, 0.025, NULL},
    {"frame 1/240 s", {{0}}, 1.0 / 240.0, 0, 1.0, NULL},
    {"frame 1/30 s", {{0}}, 1.0 / 30.0, 0, 1.0, NULL},
    {"frame 0.25 s", {{0}}, 0.25, 0, 2.0, NULL},
    {"frame 1 s", {{0}}, 1.0, 0, 2.0, NULL},
    {"frame 10 s", {{0}}, 10.0, 0, 2.0, NULL},
    {"step 1e-6 s", {{0}}, 0, 1e-6, 0.0002, NULL},
    {"step 0.1 s", {{0}}, 0, 0.1, 3.0, NULL},
    {"count 1", {{ROLE_COUNT, 1}}, FRAME, 0, 2.0, NULL},
    {"count 2", {{ROLE_COUNT, 2}}, FRAME, 0, 2.0, NULL},
    {"count 20000", {{ROLE_COUNT, 20000}}, FRAME, 0, 0.5, NULL},
    {"one point", {{ROLE_SPREAD, 0}}, FRAME, 0, 1.0, NULL},
    {"one point, 2", {{ROLE_SPREAD, 0}, {ROLE_COUNT, 2}}, FRAME, 0, 1.0, NULL},
    {"one point, 20", {{ROLE_SPREAD, 0}, {ROLE_COUNT, 20}}, FRAME, 0, 2.0, NULL},
    {"bond 0", {{ROLE_BOND, 0}}, FRAME, 0, 2.0, NULL},
    {"bond 1e6", {{ROLE_BOND, 1e6}}, FRAME, 0, 0.5, NULL},
    {"split 0", {{ROLE_SPLIT, 0}}, FRAME, 0, 2.0, NULL},
    {"split 1e6", {{ROLE_SPLIT, 1e6}}, FRAME, 0, 2.0, NULL},
    {"heat 0", {{ROLE_HEAT, 0}}, FRAME, 0, 2.0, NULL},
    {"heat 1e6", {{ROLE_HEAT, 1e6}}, FRAME, 0, 3.0, NULL},
    {"pinched glass", {{ROLE_HEAT, 3}}, FRAME, 0, 4.0, PINCHED},
};
#define CASE_COUNT (sizeof cases / sizeof cases[0])

/* ---- Backends ---------------------------------------------------------------------------- */

#define MAX_BACKENDS 8
static lava_plugin plugins[MAX_BACKENDS];
static int plugin_count;

static int by_name(const void *a, const void *b)
{
    return strcmp(((const lava_plugin *)a)->backend.name, ((const lava_plugin *)b)->backend.name);
}

static void open_backends(void)
{
    DIR *d = opendir(BACKENDS);
    if (!d) {
        fprintf(stderr, "no %s\n", BACKENDS);
        exit(1);
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL && plugin_count < MAX_BACKENDS) {
        size_t n = strlen(e->d_name);
        if (n < 4 || strcmp(e->d_name + n - 3, ".so") != 0)
            continue;
        char path[4096], err[8192];
        snprintf(path, sizeof path, "%s/%s", BACKENDS, e->d_name);
        if (lava_plugin_open(path, &plugins[plugin_count], err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            exit(1);
        }
        plugin_count++;
    }
    closedir(d);
    qsort(plugins, (size_t)plugin_count, sizeof plugins[0], by_name);
}

static int key_of(const lava_backend *b, role r)
{
    for (int k = 0; role_keys[r][k]; k++) {
        int i = lava_params_index(b->params, b->param_count, role_keys[r][k]);
        if (i >= 0)
            return i;
    }
    return -1;
}

/* ---- Catching what a backend says on stderr ---------------------------------------------- */

/* What the backend says goes to a file while a case runs, and is echoed to the log when the
   case ends (by the teardown too, so a failure's own message is never lost in the file). */
typedef struct capture { int saved; FILE *file; } capture;
static capture said_by_backend = {-1, NULL};

static void capture_begin(void)
{
    capture *c = &said_by_backend;
    fflush(stderr);
    c->file = tmpfile();
    assert_non_null(c->file);
    c->saved = dup(2);
    assert_true(c->saved >= 0);
    assert_true(dup2(fileno(c->file), 2) >= 0);
}

/* Restores stderr, echoes what was said and returns it in text (may be NULL). */
static void capture_end(char *text, size_t size)
{
    capture *c = &said_by_backend;
    if (!c->file)
        return;
    fflush(stderr);
    dup2(c->saved, 2);
    close(c->saved);
    rewind(c->file);
    char buf[8192];
    size_t n = fread(buf, 1, sizeof buf - 1, c->file);
    buf[n] = '\0';
    fclose(c->file);
    c->file = NULL;
    c->saved = -1;
    if (n)
        fprintf(stderr, "%s", buf);
    if (text && size)
        snprintf(text, size, "%s", buf);
}

static int end_capture(void **state)
{
    (void)state;
    capture_end(NULL, 0);
    return 0;
}

/* ---- Checks ------------------------------------------------------------------------------- */

typedef struct run {
    const lava_backend *be;
    const extreme_case *c;
    lava_theme theme;
    lava_lamp lamp;
    lava_sim *sim;
    double sim_time;
    long steps;
} run;

static int inside_glass(const lava_lamp *lamp, double x, double y, double z, double slack)
{
    const lava_bottle *b = &lamp->bottle;
    if (y < -slack || y > b->height + slack)
        return 0;
    double r = lava_bottle_radius(b, y) + slack;
    return x * x + z * z <= r * r;
}

#define CHECK(run, cond, ...)                                                                 \
    do {                                                                                      \
        if (!(cond)) {                                                                        \
            char what_[512];                                                                  \
            snprintf(what_, sizeof what_, __VA_ARGS__);                                       \
            fail_msg("%s, %s, t = %.4f s: %s", (run)->be->name, (run)->c->name,              \
                     (run)->sim_time, what_);                                                 \
        }                                                                                     \
    } while (0)

static void check_stats(const run *r)
{
    if (!r->be->get_stats)
        return;
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    r->be->get_stats(r->sim, &st);
    double v[] = {st.sim_time, st.wax_centre_height, st.pool_fraction, st.highest_wax,
                  st.mean_speed, st.mean_temperature};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        CHECK(r, isfinite(v[i]), "stats field %zu is %g", i, v[i]);
    CHECK(r, st.non_finite == 0, "%llu non-finite values", (unsigned long long)st.non_finite);
    CHECK(r, st.outside_glass == 0, "%llu pieces of wax outside the glass",
          (unsigned long long)st.outside_glass);
    double h = r->lamp.bottle.height;
    CHECK(r, st.wax_centre_height >= -GLASS_TOLERANCE && st.wax_centre_height <= h,
          "wax centre at %g cm", st.wax_centre_height);
    CHECK(r, st.highest_wax <= h + GLASS_TOLERANCE, "highest wax %g cm in a %g cm glass",
          st.highest_wax, h);
    CHECK(r, 0.5 * st.mean_speed * st.mean_speed <= KE_BOUND,
          "mean speed %g cm/s: kinetic energy %g cm^2/s^2 per unit mass, bound %g",
          st.mean_speed, 0.5 * st.mean_speed * st.mean_speed, KE_BOUND);
}

static void fill(const run *r, uint32_t wants, lava_frame *f)
{
    lava_demand d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.wants = wants;
    d.viewport_width = 300;
    d.viewport_height = 450;
    d.bottle_pixels = 380;
    d.visible_y0 = 0.0;
    d.visible_y1 = r->lamp.bottle.height;
    d.frame_budget = 1.0 / 60.0;
    memset(f, 0, sizeof *f);
    f->struct_size = sizeof *f;
    r->be->fill_frame(r->sim, &d, f);
}

static int finite3(const float *p) { return isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]); }

static void check_frame(const run *r)
{
    lava_frame f;
    fill(r, LAVA_WANT_SURFACE, &f);
    CHECK(r, fabs(f.sim_time - r->sim_time) < 1e-6 * (1.0 + r->sim_time),
          "frame time %g", f.sim_time);
    int planar = (f.flags & LAVA_FRAME_PLANAR) != 0;
    for (uint32_t g = 0; g < f.group_count; g++)
        for (uint32_t i = 0; i < f.groups[g].ball_count; i++) {
            const lava_ball *b = &f.groups[g].balls[i];
            CHECK(r, isfinite(b->x) && isfinite(b->y) && isfinite(b->z) && isfinite(b->radius) &&
                     isfinite(b->temperature), "group %u ball %u not finite", g, i);
            CHECK(r, b->radius > 0.0f && b->temperature >= 0.0f && b->temperature <= 1.0f,
                  "group %u ball %u: radius %g, temperature %g", g, i, b->radius,
                  b->temperature);
            CHECK(r, inside_glass(&r->lamp, b->x, b->y, b->z, GLASS_TOLERANCE),
                  "group %u ball %u at (%g, %g, %g) is outside the glass", g, i, b->x, b->y,
                  b->z);
            CHECK(r, !planar || b->z == 0.0f, "planar frame, ball at z = %g", b->z);
        }
    for (uint32_t m = 0; m < f.mesh_count; m++) {
        const lava_mesh *mesh = &f.meshes[m];
        CHECK(r, mesh->index_count % 3 == 0, "mesh %u: %u indices", m, mesh->index_count);
        for (uint32_t i = 0; i < mesh->index_count; i++)
            CHECK(r, mesh->indices[i] < mesh->vertex_count, "mesh %u index %u out of range", m,
                  i);
        for (uint32_t i = 0; i < mesh->vertex_count; i++) {
            const lava_vertex *v = &mesh->vertices[i];
            CHECK(r, finite3(v->position) && finite3(v->normal) && isfinite(v->temperature),
                  "mesh %u vertex %u not finite", m, i);
            CHECK(r, inside_glass(&r->lamp, v->position[0], v->position[1], v->position[2],
                                  GLASS_TOLERANCE),
                  "mesh %u vertex %u at (%g, %g, %g) is outside the glass", m, i,
                  v->position[0], v->position[1], v->position[2]);
            double n = sqrt(v->normal[0] * v->normal[0] + v->normal[1] * v->normal[1] +
                            v->normal[2] * v->normal[2]);
            CHECK(r, fabs(n - 1.0) < 1e-3, "mesh %u vertex %u normal of length %g", m, i, n);
        }
    }
    fill(r, LAVA_WANT_DIAGNOSTICS, &f);
    for (uint32_t i = 0; i < f.point_count; i++)
        CHECK(r, finite3(f.points[i].position) && isfinite(f.points[i].size),
              "diagnostic point %u not finite", i);
    for (uint32_t i = 0; i < f.line_count; i++)
        CHECK(r, finite3(f.lines[i].a) && finite3(f.lines[i].b), "diagnostic line %u", i);
    for (uint32_t i = 0; i < f.box_count; i++)
        CHECK(r, finite3(f.boxes[i].min) && finite3(f.boxes[i].max), "diagnostic box %u", i);
}

/* Every ball and mesh vertex of a frame, in a hash grid of cells one bound-step wide. */
typedef struct cloud {
    uint32_t points, mask;
    float *pos;              /* 3 per point */
    uint32_t *head, *next;   /* chains per hash bucket, ~0u ends one */
    double cell;
} cloud;

static uint32_t bucket(const cloud *c, long ix, long iy, long iz)
{
    return (uint32_t)((unsigned long)ix * 73856093ul ^ (unsigned long)iy * 19349663ul ^
                      (unsigned long)iz * 83492791ul) & c->mask;
}

static long cell_of(const cloud *c, float x) { return (long)floor(x / c->cell); }

static void take(const run *r, cloud *c, double cell)
{
    lava_frame f;
    fill(r, LAVA_WANT_SURFACE, &f);
    uint32_t n = 0;
    for (uint32_t g = 0; g < f.group_count; g++)
        n += f.groups[g].ball_count;
    for (uint32_t m = 0; m < f.mesh_count; m++)
        n += f.meshes[m].vertex_count;
    c->points = n;
    c->cell = cell;
    c->mask = 1;
    while (c->mask < 2 * n)
        c->mask <<= 1;
    c->mask--;
    c->pos = calloc(3 * (size_t)n + 1, sizeof *c->pos);
    c->next = calloc((size_t)n + 1, sizeof *c->next);
    c->head = malloc(((size_t)c->mask + 1) * sizeof *c->head);
    assert_true(c->pos && c->next && c->head);
    memset(c->head, 0xff, ((size_t)c->mask + 1) * sizeof *c->head);
    float *p = c->pos;
    for (uint32_t g = 0; g < f.group_count; g++)
        for (uint32_t i = 0; i < f.groups[g].ball_count; i++, p += 3) {
            p[0] = f.groups[g].balls[i].x;
            p[1] = f.groups[g].balls[i].y;
            p[2] = f.groups[g].balls[i].z;
        }
    for (uint32_t m = 0; m < f.mesh_count; m++)
        for (uint32_t i = 0; i < f.meshes[m].vertex_count; i++, p += 3)
            memcpy(p, f.meshes[m].vertices[i].position, 3 * sizeof *p);
    for (uint32_t i = 0; i < n; i++) {
        const float *q = c->pos + 3 * i;
        uint32_t h = bucket(c, cell_of(c, q[0]), cell_of(c, q[1]), cell_of(c, q[2]));
        c->next[i] = c->head[h];
        c->head[h] = i;
    }
}

/* Is some point of c within c->cell of q? */
static int near_any(const cloud *c, const float *q)
{
    long ix = cell_of(c, q[0]), iy = cell_of(c, q[1]), iz = cell_of(c, q[2]);
    double d2max = c->cell * c->cell;
    for (long dx = -1; dx <= 1; dx++)
        for (long dy = -1; dy <= 1; dy++)
            for (long dz = -1; dz <= 1; dz++)
                for (uint32_t i = c->head[bucket(c, ix + dx, iy + dy, iz + dz)]; i != ~0u;
                     i = c->next[i]) {
                    const float *p = c->pos + 3 * i;
                    double d2 = 0.0;
                    for (int k = 0; k < 3; k++)
                        d2 += ((double)p[k] - q[k]) * ((double)p[k] - q[k]);
                    if (d2 <= d2max)
                        return 1;
                }
    return 0;
}

static void drop(cloud *c)
{
    free(c->pos);
    free(c->head);
    free(c->next);
}

/* Kinetic energy per unit mass of single pieces over one physics step, from displacements.
   Backends may reorder their balls (particles sorts them by cell), so each piece is measured
   to the nearest piece of the frame before: a lower bound of its true displacement, which
   catches wax that jumps away (the stats' mean speed covers the rest). */
static void check_motion(run *r)
{
    cloud a, b;
    double reach = SPEED_BOUND * LAVA_PHYSICS_STEP;
    take(r, &a, reach);
    r->be->step(r->sim, LAVA_PHYSICS_STEP);
    r->sim_time += LAVA_PHYSICS_STEP;
    take(r, &b, reach);
    uint32_t far = 0, first = 0;
    for (uint32_t i = 0; i < b.points; i++)
        if (!near_any(&a, b.pos + 3 * i) && far++ == 0)
            first = i;
    CHECK(r, far == 0, "%u of %u pieces of wax (the first at %g, %g, %g) moved more than %g cm "
          "in one step: kinetic energy per unit mass over %g cm^2/s^2", far, b.points,
          b.pos[3 * first], b.pos[3 * first + 1], b.pos[3 * first + 2], reach, KE_BOUND);
    drop(&a);
    drop(&b);
}

/* The surface the host would extract from this frame with a cell far too small and far too
   large: the extractor clamps the cell and says so, stays inside its caps (memory bounded),
   and the surface is finite and inside the glass (give or take a cell and a ball). */
static void check_cells(const run *r)
{
    lava_frame f;
    fill(r, LAVA_WANT_SURFACE, &f);
    if (f.group_count == 0)
        return;
    double largest = 0.0;
    for (uint32_t g = 0; g < f.group_count; g++)
        for (uint32_t i = 0; i < f.groups[g].ball_count; i++)
            largest = fmax(largest, f.groups[g].balls[i].radius);
    const double cells[] = {1e-6, 1e3};
    lava_surface *ex = lava_surface_create();
    assert_non_null(ex);
    for (int k = 0; k < 2; k++) {
        lava_surface_options so = lava_surface_options_default();
        so.cell_size = cells[k];
        lava_geometry out;
        memset(&out, 0, sizeof out);
        lava_surface_report rep;
        lava_surface_build(ex, f.groups, f.group_count, &so, &out, &rep);
        CHECK(r, rep.flags & LAVA_SURFACE_CELL_CLAMPED, "cell %g cm was not reported clamped",
              cells[k]);
        CHECK(r, rep.cell_size >= so.min_cell && rep.cell_size <= so.max_cell,
              "cell %g cm used for %g", rep.cell_size, cells[k]);
        CHECK(r, rep.cells_visited <= LAVA_SURFACE_DEFAULT_MAX_CELLS &&
                 rep.triangles <= LAVA_SURFACE_DEFAULT_MAX_TRIANGLES,
              "cell %g: %llu cells, %u triangles beyond the caps", cells[k],
              (unsigned long long)rep.cells_visited, rep.triangles);
        CHECK(r, rep.triangles > 0, "cell %g cm: no surface at all (flags %x, cell %g cm, %u "
              "groups, %llu cells, %u balls)", cells[k], rep.flags, rep.cell_size,
              rep.groups_surfaced, (unsigned long long)rep.cells_visited, rep.balls_used);
        for (uint32_t i = 0; i < out.vertex_count; i++) {
            const float *p = out.vertices[i].position;
            CHECK(r, finite3(p), "surface vertex %u not finite (cell %g)", i, cells[k]);
            CHECK(r, inside_glass(&r->lamp, p[0], p[1], p[2], largest + rep.cell_size),
                  "surface vertex (%g, %g, %g) beyond the glass by more than a ball and a cell "
                  "(cell %g)", p[0], p[1], p[2], rep.cell_size);
        }
        lava_geometry_free(&out);
    }
    lava_surface_destroy(ex);
}

/* ---- One case on one backend -------------------------------------------------------------- */

typedef struct job { const lava_backend *be; const extreme_case *c; } job;

/* Resolves the case's settings as the command line would pass them. A value outside the
   backend's range must be refused with a message naming the key and the range; the case then
   runs at the nearest value allowed. Returns 0, or 1 if the case does not apply. */
static int resolve(run *r, lava_param_values *values, char *note, size_t note_size)
{
    lava_setting sets[3];
    int n = 0;
    note[0] = '\0';
    for (int k = 0; k < 3 && r->c->set[k].role != ROLE_NONE; k++) {
        const setting *s = &r->c->set[k];
        int i = key_of(r->be, s->role);
        if (i < 0) {
            if (role_missing[s->role]) {
                snprintf(note, note_size, "%s %s", r->be->name, role_missing[s->role]);
                return 2;
            }
            snprintf(note, note_size, "%s has none of %s%s%s%s%s: not applicable", r->be->name,
                     role_keys[s->role][0], role_keys[s->role][1] ? ", " : "",
                     role_keys[s->role][1] ? role_keys[s->role][1] : "",
                     role_keys[s->role][1] && role_keys[s->role][2] ? ", " : "",
                     role_keys[s->role][1] && role_keys[s->role][2] ? role_keys[s->role][2] : "");
            return 1;
        }
        const lava_param_desc *d = &r->be->params[i];
        double v = s->value;
        memset(&sets[n], 0, sizeof sets[n]);
        snprintf(sets[n].key, sizeof sets[n].key, "%s", d->key);
        snprintf(sets[n].value, sizeof sets[n].value, "%.17g", v);
        snprintf(sets[n].origin, sizeof sets[n].origin, "--set %s=%g", d->key, v);
        char err[4096];
        lava_param_values scratch;
        int rc = lava_params_resolve(r->be, &r->theme, &sets[n], 1, &scratch, err, sizeof err,
                                     NULL, NULL);
        if (v < d->min || v > d->max) {
            char range[128];
            snprintf(range, sizeof range, "between %g and %g", d->min, d->max);
            if (rc != -2 || !strstr(err, d->key) || !strstr(err, range))
                fail_msg("%s, %s: %s=%g is outside %g..%g, but the refusal was '%s'",
                         r->be->name, r->c->name, d->key, v, d->min, d->max,
                         rc ? err : "(accepted)");
            v = fmin(d->max, fmax(d->min, v));
            snprintf(sets[n].value, sizeof sets[n].value, "%.17g", v);
            size_t used = strlen(note);
            snprintf(note + used, note_size - used, "%s=%g refused ('%.300s'), ran at %g; ",
                     d->key, s->value, err, v);
        } else if (rc != 0) {
            fail_msg("%s, %s: %s", r->be->name, r->c->name, err);
        }
        n++;
    }
    char err[4096];
    if (lava_params_resolve(r->be, &r->theme, sets, n, values, err, sizeof err, NULL, NULL))
        fail_msg("%s, %s: %s", r->be->name, r->c->name, err);
    return 0;
}

static void run_case(void **state)
{
    const job *j = *state;
    run r;
    memset(&r, 0, sizeof r);
    r.be = j->be;
    r.c = j->c;
    char err[8192];
    const char *theme = r.c->theme ? r.c->theme : ASTRO;
    if (lava_theme_load(theme, &r.theme, err, sizeof err, NULL, NULL) != 0)
        fail_msg("%s", err);
    lava_param_values values;
    char note[2048];
    int applies = resolve(&r, &values, note, sizeof note);
    if (applies == 1) {
        print_message("%s\n", note);
        return;
    }
    if (applies == 2) {
        print_message("SKIPPED: %s\n", note);
        skip();
    }
    if (note[0])
        print_message("%s\n", note);
    lava_theme_lamp(&r.theme, &r.lamp);
    lava_create_info info = {sizeof info, &r.lamp, values.backend, 7};
    char said[8192];
    capture_begin();
    err[0] = '\0';
    r.sim = r.be->create(&info, err, sizeof err);
    if (!r.sim) {
        capture_end(said, sizeof said);
        fail_msg("%s, %s: create failed: %s", r.be->name, r.c->name, err);
    }
    lava_stepper clock;
    lava_stepper_init(&clock, LAVA_PHYSICS_STEP, LAVA_MAX_FRAME_TIME, LAVA_MAX_STEPS_PER_FRAME);
    double wall = 0.0, next_check = 0.0;
    while (r.sim_time < r.c->seconds - 1e-9) {
        if (r.c->direct_dt > 0.0) {
            r.be->step(r.sim, r.c->direct_dt);
            r.sim_time += r.c->direct_dt;
            r.steps++;
        } else {
            int steps = lava_stepper_advance(&clock, r.c->wall_frame, 1.0);
            wall += fmin(r.c->wall_frame, LAVA_MAX_FRAME_TIME);
            for (int i = 0; i < steps; i++) {
                r.be->step(r.sim, clock.step);
                r.sim_time += clock.step;
                r.steps++;
            }
            /* The clock neither loses nor invents time below its per-frame limit. */
            CHECK(&r, fabs(r.sim_time + clock.accumulator - wall) < 1e-9 * (1.0 + wall),
                  "%g s stepped + %g s pending after %g s of frames", r.sim_time,
                  clock.accumulator, wall);
        }
        if (r.sim_time >= next_check) {
            check_stats(&r);
            next_check = r.sim_time + 0.25;
        }
    }
    check_stats(&r);
    check_frame(&r);
    check_motion(&r);
    check_stats(&r);
    check_cells(&r);
    capture_end(said, sizeof said);
    /* Whatever a backend clamps it says on stderr, each line naming it, so a user can tell
       which part of the program changed what they asked for. */
    size_t name_len = strlen(r.be->name);
    for (const char *line = said; *line; line = strchr(line, '\n') ? strchr(line, '\n') + 1 : "")
        if (*line != '\n')
            CHECK(&r, strncmp(line, r.be->name, name_len) == 0 && line[name_len] == ':',
                  "a message that does not name the backend: '%.200s'", line);
    /* Frames longer than the stepper's limit are clamped: the host counts what it dropped. */
    if (r.c->wall_frame > LAVA_MAX_FRAME_TIME)
        CHECK(&r, clock.dropped > 0.0, "a %g s frame dropped nothing", r.c->wall_frame);
    r.be->destroy(r.sim);
}

/* The program itself, with a surface cell far too small for the extractor (inside the host
   parameter's range, so only the extractor can clamp it): one headless frame comes out, and
   the clamp is said on stderr, naming grid_cell. A cell far too large is outside the range:
   refused, naming it. */
static void test_app_cells(void **state)
{
    (void)state;
    char out[] = "/tmp/lavalamp-extremes-XXXXXX.png";
    int fd = mkstemps(out, 4);
    assert_true(fd >= 0);
    close(fd);
    char *big[] = {"lavalamp", "--headless", "--theme", ASTRO, "--backend", "particles",
                   "--backend-dir", BACKENDS, "--set", "grid_cell=1000", "--size", "60x90",
                   "--output", out, NULL};
    char said[8192];
    capture_begin();
    int rc = lava_app_main(sizeof big / sizeof big[0] - 1, big);
    capture_end(said, sizeof said);
    unlink(out);
    assert_int_equal(rc, 2);
    char range[64];
    snprintf(range, sizeof range, "between %g and %g", lava_host_params[LAVA_HOST_GRID_CELL].min,
             lava_host_params[LAVA_HOST_GRID_CELL].max);
    if (!strstr(said, "grid_cell") || !strstr(said, range))
        fail_msg("grid_cell=1000 refused without naming the range: '%s'", said);
    char *argv[] = {"lavalamp", "--headless", "--theme", ASTRO, "--backend", "particles",
                    "--backend-dir", BACKENDS, "--set", "grid_cell=1e-6", "--size", "60x90",
                    "--output", out, NULL};
    capture_begin();
    rc = lava_app_main(sizeof argv / sizeof argv[0] - 1, argv);
    capture_end(said, sizeof said);
    unlink(out);
    assert_int_equal(rc, 0);
    if (!strstr(said, "grid_cell"))
        fail_msg("grid_cell=1e-6 was clamped without a word; stderr: '%s'", said);
}

int main(void)
{
    open_backends();
    if (plugin_count < 3) {
        fprintf(stderr, "expected the three backends in %s, found %d\n", BACKENDS, plugin_count);
        return 1;
    }
    static struct CMUnitTest tests[MAX_BACKENDS * CASE_COUNT + 1];
    static job jobs[MAX_BACKENDS * CASE_COUNT];
    static char names[MAX_BACKENDS * CASE_COUNT][96];
    size_t n = 0;
    for (int b = 0; b < plugin_count; b++)
        for (size_t c = 0; c < CASE_COUNT; c++, n++) {
            jobs[n] = (job){&plugins[b].backend, &cases[c]};
            snprintf(names[n], sizeof names[n], "%s: %s", plugins[b].backend.name,
                     cases[c].name);
            tests[n] = (struct CMUnitTest){names[n], run_case, NULL, end_capture, &jobs[n]};
        }
    tests[n++] = (struct CMUnitTest){"program: grid cells", test_app_cells, NULL, end_capture,
                                     NULL};
    int failed = _cmocka_run_group_tests("extremes", tests, n, NULL, NULL);
    for (int b = 0; b < plugin_count; b++)
        lava_plugin_close(&plugins[b]);
    return failed;
}
