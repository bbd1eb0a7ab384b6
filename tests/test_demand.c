/* The demand sizes the work, for every backend in the build: a frame nobody wants is empty,
   rendering never changes the physics (the same seed gives the same lamp whether each frame
   is surfaced, only diagnosed or not asked for at all), the grid cell follows the bottle's
   size on screen, and wax outside the visible part is not surfaced. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geometry.h"
#include "params.h"
#include "plugin.h"
#include "stepper.h"
#include "surface.h"
#include "theme.h"

#define BACKENDS LAVA_TEST_BUILD_DIR "/backends"
#define ASTRO LAVA_SOURCE_DIR "/themes/astro.cfg"
#define STEPS_PER_FRAME 4          /* 1/30 s of physics a frame */
#define WARM_FRAMES 150            /* 5 simulated seconds: wax on the move */

#define MAX_BACKENDS 8
static lava_plugin plugins[MAX_BACKENDS];
static int plugin_count;
static lava_theme theme;
static lava_lamp lamp;

static int setup(void **state)
{
    (void)state;
    char err[8192];
    if (lava_theme_load(ASTRO, &theme, err, sizeof err, NULL, NULL) != 0) {
        fprintf(stderr, "%s\n", err);
        return -1;
    }
    lava_theme_lamp(&theme, &lamp);
    DIR *d = opendir(BACKENDS);
    if (!d)
        return -1;
    struct dirent *e;
    while ((e = readdir(d)) != NULL && plugin_count < MAX_BACKENDS) {
        size_t n = strlen(e->d_name);
        if (n < 4 || strcmp(e->d_name + n - 3, ".so") != 0)
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/%s", BACKENDS, e->d_name);
        if (lava_plugin_open(path, &plugins[plugin_count], err, sizeof err) != 0) {
            fprintf(stderr, "%s\n", err);
            closedir(d);
            return -1;
        }
        plugin_count++;
    }
    closedir(d);
    return plugin_count > 0 ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    for (int i = 0; i < plugin_count; i++)
        lava_plugin_close(&plugins[i]);
    return 0;
}

/* The astro lamp with the backend's defaults (and the theme's values for them), seed 7. */
static lava_sim *create(const lava_backend *be)
{
    static lava_param_values values;
    char err[8192];
    assert_int_equal(lava_params_resolve(be, &theme, NULL, 0, &values, err, sizeof err, NULL,
                                         NULL), 0);
    lava_create_info info = {sizeof info, &lamp, values.backend, 7};
    lava_sim *s = be->create(&info, err, sizeof err);
    if (!s)
        fail_msg("%s: %s", be->name, err);
    return s;
}

static lava_demand demand_for(uint32_t wants)
{
    lava_demand d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.wants = wants;
    d.viewport_width = 600;
    d.viewport_height = 900;
    d.bottle_pixels = 500;
    d.visible_y0 = 0;
    d.visible_y1 = lamp.bottle.height;
    d.frame_budget = 1.0 / 30.0;
    return d;
}

static lava_frame fill(const lava_backend *be, lava_sim *s, const lava_demand *d)
{
    lava_frame f;
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    be->fill_frame(s, d, &f);
    return f;
}

static void frame_steps(const lava_backend *be, lava_sim *s, int frames)
{
    for (int f = 0; f < frames; f++)
        for (int i = 0; i < STEPS_PER_FRAME; i++)
            be->step(s, LAVA_PHYSICS_STEP);
}

static uint32_t geometry_count(const lava_frame *f)
{
    return f->group_count + f->mesh_count;
}

static uint32_t diagnostic_count(const lava_frame *f)
{
    return f->point_count + f->line_count + f->box_count;
}

/* wants = 0 (a hidden window, a physics-only run): no geometry, no diagnostics; what is
   asked for is there (so the check can fail). */
static void test_nothing_wanted_nothing_made(void **state)
{
    (void)state;
    for (int b = 0; b < plugin_count; b++) {
        const lava_backend *be = &plugins[b].backend;
        lava_sim *s = create(be);
        frame_steps(be, s, WARM_FRAMES);
        lava_demand none = demand_for(0), surface = demand_for(LAVA_WANT_SURFACE),
                    diag = demand_for(LAVA_WANT_DIAGNOSTICS);
        lava_frame f = fill(be, s, &none);
        if (geometry_count(&f) || diagnostic_count(&f) || f.groups || f.meshes || f.points ||
            f.lines || f.boxes)
            fail_msg("%s: %u groups, %u meshes, %u diagnostics with nothing wanted", be->name,
                     f.group_count, f.mesh_count, diagnostic_count(&f));
        f = fill(be, s, NULL);
        assert_int_equal(geometry_count(&f) + diagnostic_count(&f), 0);
        f = fill(be, s, &surface);
        if (geometry_count(&f) == 0 || diagnostic_count(&f) != 0)
            fail_msg("%s: surface wanted: %u pieces of geometry, %u diagnostics", be->name,
                     geometry_count(&f), diagnostic_count(&f));
        f = fill(be, s, &diag);
        if (diagnostic_count(&f) == 0 || geometry_count(&f) != 0)
            fail_msg("%s: diagnostics wanted: %u diagnostics, %u pieces of geometry", be->name,
                     diagnostic_count(&f), geometry_count(&f));
        be->destroy(s);
    }
}

static lava_stats stats_of(const lava_backend *be, lava_sim *s)
{
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    be->get_stats(s, &st);
    return st;
}

/* Bit for bit: the same seed and steps give the same stats whatever was drawn. */
static void expect_same(const char *name, const char *what, const lava_stats *a,
                        const lava_stats *b)
{
    if (a->sim_time != b->sim_time || a->blob_count != b->blob_count ||
        a->splits != b->splits || a->merges != b->merges || a->collisions != b->collisions ||
        a->wax_centre_height != b->wax_centre_height || a->pool_fraction != b->pool_fraction ||
        a->highest_wax != b->highest_wax || a->mean_speed != b->mean_speed ||
        a->mean_temperature != b->mean_temperature)
        fail_msg("%s: %s changed the physics: blobs %u/%u, splits %llu/%llu, centre %.17g/%.17g,"
                 " speed %.17g/%.17g", name, what, a->blob_count, b->blob_count,
                 (unsigned long long)a->splits, (unsigned long long)b->splits,
                 a->wax_centre_height, b->wax_centre_height, a->mean_speed, b->mean_speed);
}

static void test_rendering_leaves_physics_alone(void **state)
{
    (void)state;
    lava_surface *surface = lava_surface_create();
    lava_geometry wax = {0};
    assert_non_null(surface);
    for (int b = 0; b < plugin_count; b++) {
        const lava_backend *be = &plugins[b].backend;
        if (!be->get_stats)
            continue;
        lava_sim *bare = create(be), *none = create(be), *full = create(be), *diag = create(be);
        lava_demand want_none = demand_for(0), want_all = demand_for(LAVA_WANT_SURFACE |
                                                                     LAVA_WANT_DIAGNOSTICS),
                    want_diag = demand_for(LAVA_WANT_DIAGNOSTICS);
        for (int f = 0; f < 2 * WARM_FRAMES; f++) {
            frame_steps(be, bare, 1);
            frame_steps(be, none, 1);
            frame_steps(be, full, 1);
            frame_steps(be, diag, 1);
            fill(be, none, &want_none);
            fill(be, diag, &want_diag);
            lava_frame fr = fill(be, full, &want_all);
            lava_surface_build(surface, fr.groups, fr.group_count, NULL, &wax, NULL);
        }
        lava_stats s_bare = stats_of(be, bare), s_none = stats_of(be, none),
                   s_full = stats_of(be, full), s_diag = stats_of(be, diag);
        /* The lamp did something worth comparing. */
        assert_true(s_bare.sim_time > 9.9);
        assert_true(s_bare.mean_speed > 0.0);
        expect_same(be->name, "fill_frame with nothing wanted", &s_bare, &s_none);
        expect_same(be->name, "surfacing every frame", &s_bare, &s_full);
        expect_same(be->name, "diagnostics every frame", &s_bare, &s_diag);
        be->destroy(bare);
        be->destroy(none);
        be->destroy(full);
        be->destroy(diag);
    }
    lava_geometry_free(&wax);
    lava_surface_destroy(surface);
}

/* The grid cell covers LAVA_SURFACE_PIXELS_PER_CELL pixels of the bottle on screen, within the bounds:
   a preview gets a coarse grid, a 4K lamp the finest one. */
static void test_cell_follows_the_view(void **state)
{
    (void)state;
    double h = lamp.bottle.height;
    double preview = lava_surface_cell_for_view(h, 200.0, LAVA_SURFACE_PIXELS_PER_CELL);
    double window = lava_surface_cell_for_view(h, 600.0, LAVA_SURFACE_PIXELS_PER_CELL);
    double huge = lava_surface_cell_for_view(h, 1e5, LAVA_SURFACE_PIXELS_PER_CELL);
    assert_true(fabs(window / h * 600.0 - LAVA_SURFACE_PIXELS_PER_CELL) < 1e-9);
    assert_true(fabs(preview / window - 3.0) < 1e-9);
    assert_true(huge == LAVA_SURFACE_DEFAULT_MIN_CELL);
    assert_true(lava_surface_cell_for_view(h, 1.0, LAVA_SURFACE_PIXELS_PER_CELL) ==
                LAVA_SURFACE_DEFAULT_MAX_CELL);
}

/* Zoomed in on the lower half: no wax surfaced above it (a cell of slack), and less work than
   the whole glass. */
static void test_hidden_wax_not_surfaced(void **state)
{
    (void)state;
    lava_surface *surface = lava_surface_create();
    assert_non_null(surface);
    lava_geometry all = {0}, part = {0};
    for (int b = 0; b < plugin_count; b++) {
        const lava_backend *be = &plugins[b].backend;
        lava_sim *s = create(be);
        lava_demand d = demand_for(LAVA_WANT_SURFACE);
        frame_steps(be, s, 2 * WARM_FRAMES);
        lava_frame f = fill(be, s, &d);
        if (f.group_count == 0) {   /* meshes only: the backend's own geometry */
            be->destroy(s);
            continue;
        }
        lava_surface_options so = lava_surface_options_default();
        so.cell_size = lava_surface_cell_for_view(lamp.bottle.height, 900.0, LAVA_SURFACE_PIXELS_PER_CELL);
        lava_surface_report whole, lower;
        assert_int_equal(lava_surface_build(surface, f.groups, f.group_count, &so, &all,
                                            &whole), 0);
        float top = 0.0f;
        for (uint32_t v = 0; v < all.vertex_count; v++)
            top = fmaxf(top, all.vertices[v].position[1]);
        so.y_min = 0.0;
        so.y_max = 0.25 * top;
        assert_int_equal(lava_surface_build(surface, f.groups, f.group_count, &so, &part,
                                            &lower), 0);
        assert_true(part.vertex_count > 0);
        for (uint32_t v = 0; v < part.vertex_count; v++)
            if (part.vertices[v].position[1] > so.y_max + lower.cell_size * 1.01)
                fail_msg("%s: a vertex at y = %g above the visible %g", be->name,
                         part.vertices[v].position[1], so.y_max);
        if (lower.cells_visited >= whole.cells_visited)
            fail_msg("%s: %llu cells for a quarter of the wax, %llu for all of it", be->name,
                     (unsigned long long)lower.cells_visited,
                     (unsigned long long)whole.cells_visited);
        be->destroy(s);
    }
    lava_geometry_free(&all);
    lava_geometry_free(&part);
    lava_surface_destroy(surface);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_nothing_wanted_nothing_made),
        cmocka_unit_test(test_rendering_leaves_physics_alone),
        cmocka_unit_test(test_cell_follows_the_view),
        cmocka_unit_test(test_hidden_wax_not_surfaced),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
