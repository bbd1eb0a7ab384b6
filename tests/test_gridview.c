/* The G key's grid view: the cells a ball's surface passes through, three lattice edges each,
   after the backend's own lines; every surface triangle lies in a drawn cell; the cap holds. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geometry.h"
#include "gridview.h"
#include "surface.h"

static void ball_surface(lava_geometry *wax, double cell)
{
    static const lava_ball ball = {0.3f, 2.1f, -0.4f, 1.5f, 0.5f};
    lava_metaball_group group = {&ball, 1, 7};
    lava_surface *s = lava_surface_create();
    assert_non_null(s);
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = cell;
    lava_surface_report r;
    assert_int_equal(lava_surface_build(s, &group, 1, &o, wax, &r), 0);
    assert_true(fabs(r.cell_size - cell) < 1e-12);
    assert_true(wax->index_count > 300);
    lava_surface_destroy(s);
}

/* Whole multiples of the cell, to float precision. */
static int on_lattice(float v, double cell)
{
    double k = v / cell;
    return fabs(k - round(k)) < 1e-3;
}

static void test_cells_of_a_ball(void **state)
{
    (void)state;
    const double cell = 0.2;
    lava_geometry wax = {0};
    ball_surface(&wax, cell);
    const lava_diag_line extra[2] = {{{0, 0, 0}, {1, 1, 1}, {1, 0, 0}},
                                     {{2, 2, 2}, {3, 3, 3}, {0, 1, 0}}};
    lava_grid_view g = {0};
    assert_int_equal(lava_grid_view_build(&g, &wax, 0, cell, extra, 2, 1000000), 0);
    assert_false(g.capped);
    assert_true(g.cell_count > 50);
    assert_int_equal(g.line_count, 2 + 3 * g.cell_count);
    assert_memory_equal(g.lines, extra, sizeof extra);
    /* Every grid line is one lattice edge: axis-aligned, one cell long, on lattice points. */
    for (uint32_t i = 2; i < g.line_count; i++) {
        const lava_diag_line *l = &g.lines[i];
        int moved = 0;
        for (int a = 0; a < 3; a++) {
            assert_true(on_lattice(l->a[a], cell) && on_lattice(l->b[a], cell));
            double d = (double)l->b[a] - l->a[a];
            if (fabs(d) > 1e-6) {
                assert_true(fabs(d - cell) < 1e-5);
                moved++;
            }
        }
        assert_int_equal(moved, 1);
    }
    /* Every triangle's centroid lies in a cell whose lowest corner starts drawn lines. */
    for (uint32_t t = 0; t + 2 < wax.index_count; t += 3) {
        double c[3] = {0, 0, 0};
        for (int v = 0; v < 3; v++)
            for (int a = 0; a < 3; a++)
                c[a] += wax.vertices[wax.indices[t + v]].position[a] / 3.0;
        float o[3];
        for (int a = 0; a < 3; a++)
            o[a] = (float)(floor(c[a] / cell) * cell);
        int found = 0;
        for (uint32_t i = 2; i < g.line_count && !found; i += 3)
            found = fabsf(g.lines[i].a[0] - o[0]) < 1e-5f && fabsf(g.lines[i].a[1] - o[1]) < 1e-5f &&
                    fabsf(g.lines[i].a[2] - o[2]) < 1e-5f;
        if (!found)
            fail_msg("triangle %u at (%g, %g, %g) lies in no drawn cell", t / 3, c[0], c[1], c[2]);
    }
    /* A finer grid: more cells for the same ball. */
    uint32_t coarse = g.cell_count;
    lava_geometry_clear(&wax);
    ball_surface(&wax, cell / 2);
    assert_int_equal(lava_grid_view_build(&g, &wax, 0, cell / 2, NULL, 0, 1000000), 0);
    assert_true(g.cell_count > 3 * coarse);
    lava_grid_view_free(&g);
    lava_geometry_free(&wax);
}

/* Only the surface's part of the list counts (a backend's meshes come first); the cap stops
   the view, says so, and bad input draws no grid but keeps the backend's lines. */
static void test_first_index_cap_and_bad_input(void **state)
{
    (void)state;
    lava_geometry wax = {0};
    ball_surface(&wax, 0.2);
    lava_grid_view g = {0};
    assert_int_equal(lava_grid_view_build(&g, &wax, wax.index_count, 0.2, NULL, 0, 1000), 0);
    assert_int_equal(g.line_count, 0);
    assert_int_equal(lava_grid_view_build(&g, &wax, 0, 0.2, NULL, 0, 10), 0);
    assert_true(g.capped);
    assert_int_equal(g.cell_count, 10);
    assert_int_equal(g.line_count, 30);
    const lava_diag_line one = {{0, 0, 0}, {1, 0, 0}, {1, 1, 1}};
    assert_int_equal(lava_grid_view_build(&g, &wax, 0, NAN, &one, 1, 1000), 0);
    assert_int_equal(g.line_count, 1);
    assert_int_equal(lava_grid_view_build(&g, &wax, 0, -1.0, &one, 1, 1000), 0);
    assert_int_equal(g.line_count, 1);
    assert_int_equal(lava_grid_view_build(&g, NULL, 0, 0.2, NULL, 0, 1000), 0);
    assert_int_equal(g.line_count, 0);
    lava_grid_view_free(&g);
    lava_geometry_free(&wax);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_cells_of_a_ball),
        cmocka_unit_test(test_first_index_cap_and_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
