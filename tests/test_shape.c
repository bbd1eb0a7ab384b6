/* Shape measures the benchmark reads the drawn wax with (src/shape.c): how deep two blobs'
   surfaces press into each other, and the surface's count of the blending bridges a blob's
   measures leave out. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "shape.h"
#include "surface.h"

#define PI 3.14159265358979323846
#define SUPPORT 2.0
#define CELL 0.05

/* The iso radius of a lone ball of SUPPORT at the default threshold. */
static double iso_radius(void)
{
    return lava_surface_iso_radius(SUPPORT, LAVA_SURFACE_DEFAULT_THRESHOLD, 1.0);
}

/* Each ball its own group (blob ids 1, 2, ...), surfaced at CELL into g; labels each
   triangle's piece into *piece (freed by the caller) and returns the piece count. */
static uint32_t surface_balls(const lava_ball *balls, uint32_t count, lava_geometry *g,
                              uint32_t **piece)
{
    lava_metaball_group groups[4];
    for (uint32_t i = 0; i < count; i++)
        groups[i] = (lava_metaball_group){&balls[i], 1, i + 1};
    lava_surface *s = lava_surface_create();
    assert_non_null(s);
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = CELL;
    o.min_cell = CELL;
    assert_int_equal(lava_surface_build(s, groups, count, &o, g, NULL), 0);
    lava_surface_destroy(s);
    *piece = malloc((g->index_count / 3 + 1) * sizeof **piece);
    uint32_t *scratch = malloc((2 * (size_t)g->vertex_count + 1) * sizeof *scratch);
    assert_non_null(*piece);
    assert_non_null(scratch);
    uint32_t n = lava_shape_pieces(g->indices, g->index_count, g->vertex_count, *piece, scratch);
    free(scratch);
    return n;
}

/* Two balls `apart` cm apart along a slanted line, each its own blob. */
static double sphere_contact(double apart)
{
    const double dir[3] = {0.6, 0.64, 0.48}; /* unit, off every axis */
    lava_ball balls[2] = {{0.1f, 10.0f, -0.2f, (float)SUPPORT, 0.5f},
                          {(float)(0.1 + apart * dir[0]), (float)(10.0 + apart * dir[1]),
                           (float)(-0.2 + apart * dir[2]), (float)SUPPORT, 0.5f}};
    lava_geometry g;
    memset(&g, 0, sizeof g);
    uint32_t *piece;
    assert_int_equal(surface_balls(balls, 2, &g, &piece), 2);
    double d = lava_shape_contact_depth(g.vertices, g.indices, g.index_count, piece, 0, 1);
    free(piece);
    lava_geometry_free(&g);
    return d;
}

/* Two spheres of radius r whose centres are d apart overlap by 2r - d: the point of each
   nearest the other's centre lies that deep inside it. Apart, nothing is inside. */
static void test_overlapping_spheres_press_by_their_overlap(void **state)
{
    (void)state;
    const double r = iso_radius();
    double overlap = sphere_contact(1.4);
    print_message("spheres of r %.3f cm 1.4 cm apart: contact %.4f cm (overlap %.4f)\n", r,
                  overlap, 2 * r - 1.4);
    assert_true(fabs(overlap - (2 * r - 1.4)) < 0.01);
    assert_true(fabs(sphere_contact(1.0) - (2 * r - 1.0)) < 0.01);
    assert_true(sphere_contact(2.0 * r + 0.1) == 0.0);
    assert_true(sphere_contact(3.0) == 0.0);
}

/* A small blob wholly inside a large one presses in as far as its deepest point: the one
   nearest the large one's centre, r - 0.3 from it (the small one sits 0.3 cm off centre). */
static void test_blob_inside_another(void **state)
{
    (void)state;
    const double big_support = 4.0;
    lava_ball balls[2] = {{0.0f, 8.0f, 0.0f, (float)big_support, 0.5f},
                          {0.3f, 8.0f, 0.0f, (float)SUPPORT, 0.5f}};
    lava_geometry g;
    memset(&g, 0, sizeof g);
    uint32_t *piece;
    assert_int_equal(surface_balls(balls, 2, &g, &piece), 2);
    double big = lava_surface_iso_radius(big_support, LAVA_SURFACE_DEFAULT_THRESHOLD, 1.0);
    double d = lava_shape_contact_depth(g.vertices, g.indices, g.index_count, piece, 0, 1);
    double expected = big - (iso_radius() - 0.3);
    print_message("blob inside another: contact %.4f cm (expected %.4f)\n", d, expected);
    assert_true(fabs(d - expected) < 0.01);
    free(piece);
    lava_geometry_free(&g);
}

/* A merge shown gradually draws a bridge between the pair: the report counts its triangles,
   the call's last, and what comes before them is the two blobs' own surfaces. Without
   blending there is none. */
static void test_bridges_are_counted_last(void **state)
{
    (void)state;
    lava_ball balls[2] = {{0.0f, 10.0f, 0.0f, (float)SUPPORT, 0.5f},
                          {1.2f, 10.0f, 0.0f, (float)SUPPORT, 0.5f}};
    lava_metaball_group apart[2] = {{&balls[0], 1, 1}, {&balls[1], 1, 2}};
    lava_metaball_group merged = {balls, 2, 1};
    lava_surface *s = lava_surface_create();
    assert_non_null(s);
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = 0.1;
    o.blend_time = 0.4;
    o.time = 1.0;
    lava_surface_report rep;
    assert_int_equal(lava_surface_build(s, apart, 2, &o, &g, &rep), 0);
    assert_int_equal(rep.bridge_triangles, 0);
    o.time = 1.05;
    assert_int_equal(lava_surface_build(s, &merged, 1, &o, &g, &rep), 0);
    assert_true(rep.bridge_triangles > 0);
    uint32_t own = g.index_count - 3 * rep.bridge_triangles;
    uint32_t *piece = malloc((g.index_count / 3 + 1) * sizeof *piece);
    uint32_t *scratch = malloc((2 * (size_t)g.vertex_count + 1) * sizeof *scratch);
    assert_non_null(piece);
    assert_non_null(scratch);
    assert_int_equal(lava_shape_pieces(g.indices, own, g.vertex_count, piece, scratch), 2);
    o.blend_time = 0.0;
    assert_int_equal(lava_surface_build(s, &merged, 1, &o, &g, &rep), 0);
    assert_int_equal(rep.bridge_triangles, 0);
    free(piece);
    free(scratch);
    lava_geometry_free(&g);
    lava_surface_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_overlapping_spheres_press_by_their_overlap),
        cmocka_unit_test(test_blob_inside_another),
        cmocka_unit_test(test_bridges_are_counted_last),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
