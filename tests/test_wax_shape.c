/* The wax as the program draws it (src/session.c's surface options, src/surface.c): each blob
   encloses its own wax's volume, a blob at rest is as smooth as an ellipsoid, a small drop is
   round, the default lamp's blobs keep their volumes frame after frame, and a 2D backend's
   wax is round wax, not a relief in its plane. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lavalamp/prng.h"
#include "session.h"
#include "shape.h"
#include "stepper.h"
#include "surface.h"

/* The particles backend's default lamp: 1500 particles in astro's wax, spacing h, each
   reported as a ball of support 2.2 h (backends/particles/sim.h). */
#define SPACING 0.53
#define SUPPORT (2.2 * SPACING)

/* A blob at rest: particles on a face-centred cubic lattice (as relaxed wax packs) at number
   density 1 / h^3, inside a sphere of `radius` at `centre`, each nudged by up to 0.1 h (the
   disorder of settled wax). Returns the count. */
static uint32_t resting_blob(lava_ball *out, uint32_t max, double radius, const double c[3],
                             uint64_t seed)
{
    const double a = cbrt(4.0) * SPACING; /* the cube of an fcc cell holds 4 particles */
    static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    lava_prng rng;
    lava_prng_seed(&rng, seed);
    uint32_t n = 0;
    int span = (int)(radius / a) + 2;
    for (int i = -span; i <= span; i++)
        for (int j = -span; j <= span; j++)
            for (int k = -span; k <= span; k++)
                for (int b = 0; b < 4 && n < max; b++) {
                    double p[3] = {(i + basis[b][0]) * a, (j + basis[b][1]) * a,
                                   (k + basis[b][2]) * a};
                    if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2] > radius * radius)
                        continue;
                    for (int q = 0; q < 3; q++)
                        p[q] += c[q] + 0.1 * SPACING * (2.0 * lava_prng_uniform(&rng) - 1.0);
                    out[n++] = (lava_ball){(float)p[0], (float)p[1], (float)p[2],
                                           (float)SUPPORT, 0.5f};
                }
    return n;
}

/* The session's surface options for balls of wax h^3 each at the default 600x900 view's
   cell. */
static lava_surface_options wax_options(void)
{
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = 0.49;
    o.support_scale = LAVA_SESSION_WAX_SUPPORT;
    o.ball_volume = SPACING * SPACING * SPACING;
    return o;
}

/* Each triangle's piece of g (the caller frees it), and the number of pieces. */
static uint32_t *pieces_of(const lava_geometry *g, uint32_t *count)
{
    uint32_t *piece = malloc((g->index_count / 3 + 1) * sizeof *piece);
    uint32_t *scratch = malloc((2 * (size_t)g->vertex_count + 1) * sizeof *scratch);
    assert_non_null(piece);
    assert_non_null(scratch);
    *count = lava_shape_pieces(g->indices, g->index_count, g->vertex_count, piece, scratch);
    free(scratch);
    return piece;
}

/* Measures the one piece `g` holds. */
static void measure_one(const lava_geometry *g, lava_shape *sh)
{
    uint32_t count, *piece = pieces_of(g, &count);
    assert_int_equal(count, 1);
    assert_int_equal(lava_shape_measure(g->vertices, g->indices, g->index_count, piece, 0, sh),
                     0);
    free(piece);
}

/* A blob settled mid-bottle is smooth: its surface strays from its moment ellipsoid by under
   1% of its mean radius, and encloses its wax to 5%. The same particles drawn as one bump
   each (the field of the balls as reported) stray several times as far and enclose twice
   the wax: what the wide support and the solved level take away. */
static void test_resting_blob_is_smooth_and_true_to_volume(void **state)
{
    (void)state;
    enum { MAX = 4096 };
    lava_ball *balls = malloc(MAX * sizeof *balls);
    assert_non_null(balls);
    const double centre[3] = {0.3, 20.0, -0.2};
    uint32_t n = resting_blob(balls, MAX, 2.5, centre, 7);
    assert_true(n > 200);
    lava_metaball_group grp = {balls, n, 1};
    lava_surface *s = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_options o = wax_options();
    lava_surface_report rep;
    assert_int_equal(lava_surface_build(s, &grp, 1, &o, &g, &rep), 0);
    assert_int_equal(rep.groups_volume_true, 1);
    lava_shape sh;
    measure_one(&g, &sh);
    double wax = n * o.ball_volume;
    assert_true(fabs(sh.volume / wax - 1.0) < 0.05);
    double smooth = sh.rms / sh.mean_radius;
    assert_true(smooth < 0.01);

    lava_surface_options bumps = lava_surface_options_default();
    bumps.cell_size = o.cell_size;
    assert_int_equal(lava_surface_build(s, &grp, 1, &bumps, &g, &rep), 0);
    lava_shape raw;
    measure_one(&g, &raw);
    print_message("resting blob of %u particles: surface %.2f%% of its mean radius from its "
                  "ellipsoid, %.3f of its wax (one bump each: %.2f%%, %.3f)\n", n,
                  100.0 * smooth, sh.volume / wax, 100.0 * raw.rms / raw.mean_radius,
                  raw.volume / wax);
    assert_true(raw.volume / wax > 1.5);
    assert_true(raw.rms / raw.mean_radius > 2.0 * smooth);

    lava_geometry_free(&g);
    lava_surface_destroy(s);
    free(balls);
}

/* How deep the two pieces of g press into each other (lava_shape_contact_depth), and the gap
   between them along x (negative where they overlap). */
static double contact_depth(const lava_geometry *g, double *gap)
{
    uint32_t count, *piece = pieces_of(g, &count);
    assert_int_equal(count, 2);
    double depth = lava_shape_contact_depth(g->vertices, g->indices, g->index_count, piece, 0, 1);
    double right_of[2] = {-INFINITY, -INFINITY}, left_of[2] = {INFINITY, INFINITY};
    for (uint32_t t = 0; t < g->index_count; t++) {
        float x = g->vertices[g->indices[t]].position[0];
        uint32_t p = piece[t / 3];
        right_of[p] = fmax(right_of[p], x);
        left_of[p] = fmin(left_of[p], x);
    }
    /* Whichever piece is on the left: the gap from its right edge to the other's left. */
    *gap = right_of[0] < right_of[1] ? left_of[1] - right_of[0] : left_of[0] - right_of[1];
    free(piece);
    return depth;
}

/* Two blobs driven into each other (their packings cut flat and overlapping by 1.5
   spacings, as a hard collision presses them for a moment) are two surfaces that meet and
   flatten: no vertex of one lies deeper than 0.05 cm inside the other, and each keeps its
   wax. Surfaced each on its own field, they overlap. */
static void test_blobs_in_contact_do_not_interpenetrate(void **state)
{
    (void)state;
    enum { MAX = 4096 };
    lava_ball *balls = malloc(2 * MAX * sizeof *balls);
    assert_non_null(balls);
    const double radius = 2.0, gap = -1.5 * SPACING;
    const double a[3] = {-(radius + 0.5 * gap), 18.0, 0.0}, b[3] = {radius + 0.5 * gap, 18.0, 0.0};
    /* Spheres a little larger than their gap allows, then the halves past the contact plane
       dropped, so the two packings meet flat, 1.4 spacings apart. */
    uint32_t na = resting_blob(balls, MAX, radius + 0.5 * gap, a, 11), nb = 0;
    uint32_t keep = 0;
    for (uint32_t i = 0; i < na; i++)
        if (balls[i].x <= -0.5 * gap)
            balls[keep++] = balls[i];
    na = keep;
    lava_ball *second = balls + na;
    nb = resting_blob(second, MAX, radius + 0.5 * gap, b, 12);
    keep = 0;
    for (uint32_t i = 0; i < nb; i++)
        if (second[i].x >= 0.5 * gap)
            second[keep++] = second[i];
    nb = keep;
    lava_metaball_group groups[2] = {{balls, na, 1}, {second, nb, 2}};
    lava_surface *s = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_options o = wax_options();
    lava_surface_report rep;
    /* The frame before this one: each blob sees the other at the level it was drawn at. */
    assert_int_equal(lava_surface_build(s, groups, 2, &o, &g, &rep), 0);
    assert_int_equal(lava_surface_build(s, groups, 2, &o, &g, &rep), 0);
    assert_int_equal(rep.groups_volume_true, 2);
    assert_true(rep.volume_error_max < 0.05);
    double between;
    double deepest = contact_depth(&g, &between);
    print_message("blobs in contact: deepest vertex %.3f cm inside the other, gap %.3f cm\n",
                  deepest, between);
    assert_true(deepest < 0.05);
    assert_true(between < 0.05); /* they do meet: a contact, not a gap */

    /* Each alone (two calls, so neither sees the other). */
    assert_int_equal(lava_surface_build(s, &groups[0], 1, &o, &g, &rep), 0);
    o.append = 1;
    assert_int_equal(lava_surface_build(s, &groups[1], 1, &o, &g, &rep), 0);
    double apart = contact_depth(&g, &between);
    print_message("surfaced apart: deepest %.3f cm\n", apart);
    assert_true(apart > 0.1);
    lava_geometry_free(&g);
    lava_surface_destroy(s);
    free(balls);
}

/* Drops of one, two and five particles are round and hold their wax: the widened support
   would otherwise draw each particle as a ball 2.4 supports wide. */
static void test_small_drops_hold_their_wax(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_options o = wax_options();
    const uint32_t sizes[] = {1, 2, 5};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++) {
        lava_ball balls[5];
        for (uint32_t k = 0; k < sizes[i]; k++)
            balls[k] = (lava_ball){(float)(0.6 * SPACING * (k % 2)),
                                   (float)(15.0 + 0.6 * SPACING * (k / 2)), 0.0f,
                                   (float)SUPPORT, 0.3f};
        lava_metaball_group grp = {balls, sizes[i], 10 + (uint32_t)i};
        lava_surface_report rep;
        assert_int_equal(lava_surface_build(s, &grp, 1, &o, &g, &rep), 0);
        lava_shape sh;
        measure_one(&g, &sh);
        double wax = sizes[i] * o.ball_volume;
        assert_true(fabs(sh.volume / wax - 1.0) < 0.05);
        assert_true(sh.height / sh.width < 1.5 && sh.height / sh.width > 0.67);
        assert_true(rep.cell_size <= o.cell_size);
    }
    lava_geometry_free(&g);
    lava_surface_destroy(s);
}

/* A blob's level is kept from call to call: the next frame of a barely moved blob needs one
   pass, not a new solve. */
static void test_kept_level_needs_one_pass(void **state)
{
    (void)state;
    enum { MAX = 4096 };
    lava_ball *balls = malloc(MAX * sizeof *balls);
    assert_non_null(balls);
    const double centre[3] = {0.0, 12.0, 0.0};
    uint32_t n = resting_blob(balls, MAX, 2.0, centre, 3);
    lava_metaball_group grp = {balls, n, 4};
    lava_surface *s = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_options o = wax_options();
    lava_surface_report first, next;
    assert_int_equal(lava_surface_build(s, &grp, 1, &o, &g, &first), 0);
    assert_true(first.passes >= 1);
    for (uint32_t i = 0; i < n; i++)
        balls[i].y += 0.02f; /* rising a little */
    assert_int_equal(lava_surface_build(s, &grp, 1, &o, &g, &next), 0);
    assert_int_equal(next.passes, 1);
    assert_true(next.volume_error_max < 0.03);
    lava_geometry_free(&g);
    lava_surface_destroy(s);
    free(balls);
}

/* astro with `backend` at its default level, seed 1, seen as a 600x900 view at 30 fps asks
   for its wax. */
static void open_lamp(const char *backend, lava_session *s, lava_camera *cam, lava_demand *d)
{
    lava_session_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.quality = LAVA_QUALITY_BACKEND_DEFAULT;
    cfg.seed = 1;
    char err[4096];
    if (lava_session_open(s, &cfg, "astro", backend, err, sizeof err) != 0)
        fail_msg("%s", err);
    lava_session_camera(s, 600, 900, cam);
    lava_session_view_demand(s, cam, 600, 900, 30.0, d);
    d->wants = LAVA_WANT_SURFACE;
}

/* The default lamp, as the program makes its frames: after 20 simulated seconds every blob
   is drawn at its wax's volume, and so is the whole lamp. */
static void test_default_lamp_keeps_its_volume(void **state)
{
    (void)state;
    lava_session s;
    lava_camera cam;
    lava_demand d;
    open_lamp("particles", &s, &cam, &d);
    lava_surface *fresh = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    int planar = 0;
    for (int frame = 1; frame <= 600; frame++) {
        for (int i = 0; i < (int)lround(1.0 / 30.0 / LAVA_PHYSICS_STEP); i++)
            lava_session_step(&s, LAVA_PHYSICS_STEP);
        lava_session_make_view_frame(&s, &cam, &planar, 600, 900, 30.0, &d, 1.0);
    }
    lava_surface_options so;
    lava_surface_report rep;
    lava_session_wax_into(&s, fresh, &d, 1.0, 1, &g, &so, &rep);
    assert_true(rep.groups_surfaced > 0);
    assert_int_equal(rep.groups_volume_true, rep.groups_surfaced);
    assert_true(rep.volume_error_max < 0.05);
    lava_shape sh;
    double total = 0;
    uint32_t pieces, *piece = pieces_of(&g, &pieces);
    for (uint32_t p = 0; p < pieces; p++)
        if (lava_shape_measure(g.vertices, g.indices, g.index_count, piece, p, &sh) == 0)
            total += sh.volume;
    assert_true(fabs(total / s.lamp.wax_volume - 1.0) < 0.05);
    free(piece);
    lava_geometry_free(&g);
    lava_surface_destroy(fresh);
    lava_session_close(&s);
}

/* The extents of piece p of g (lo, hi) and its triangles; *pressed: whether any vertex lies
   on the bottle's glass (within 0.05 cm), where the session presses wax flat. */
static uint32_t piece_box(const lava_geometry *g, const uint32_t *piece, uint32_t p,
                          const lava_bottle *bottle, float lo[3], float hi[3], int *pressed)
{
    uint32_t triangles = 0;
    *pressed = 0;
    for (int k = 0; k < 3; k++) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
    for (uint32_t t = 0; t < g->index_count / 3; t++) {
        if (piece[t] != p)
            continue;
        triangles++;
        for (int c = 0; c < 3; c++) {
            const float *v = g->vertices[g->indices[3 * t + c]].position;
            for (int k = 0; k < 3; k++) {
                lo[k] = v[k] < lo[k] ? v[k] : lo[k];
                hi[k] = v[k] > hi[k] ? v[k] : hi[k];
            }
            if (lava_bottle_radius(bottle, v[1]) - hypot(v[0], v[2]) < 0.05)
                *pressed = 1;
        }
    }
    return triangles;
}

/* box2d's lamp (its wax all in the plane z = 0) as the program draws it, sampled every 5 s
   over 2 minutes: every blob about as deep as it is wide and smooth, the pool round too, and
   each blob enclosing its share of the lamp's wax. Drawn as a relief in the plane, the wax
   would be a few body radii deep whatever its width (a free blob 0.3 as deep as wide). */
static void test_planar_wax_is_round(void **state)
{
    (void)state;
    lava_session s;
    lava_camera cam;
    lava_demand d;
    open_lamp("box2d", &s, &cam, &d);
    lava_surface *surface = lava_surface_create();
    assert_non_null(surface);
    lava_geometry wax;
    memset(&wax, 0, sizeof wax);
    int planar = 0, pools = 0, free_blobs = 0;
    double enclosed = 0.0, volume = 0.0, rough = 0.0, free_volume = 0.0;
    double depth_min = INFINITY, depth_max = 0.0, pool_depth_min = INFINITY, volume_off = 0.0;
    uint32_t untrue = 0;
    for (int frame = 1; frame <= 30 * 120; frame++) {
        for (int i = 0; i < (int)lround(1.0 / 30.0 / LAVA_PHYSICS_STEP); i++)
            lava_session_step(&s, LAVA_PHYSICS_STEP);
        lava_session_make_view_frame(&s, &cam, &planar, 600, 900, 30.0, &d, 1.0);
        if (frame % 150 != 0)
            continue;
        /* Drawn unblended, so that no bridge of a merge or split under way stands for a
           blob. */
        lava_surface_options so;
        lava_surface_report rep;
        lava_session_wax_into(&s, surface, &d, 1.0, 0, &wax, &so, &rep);
        assert_int_equal(rep.bridge_triangles, 0);
        uint32_t pieces, *piece = pieces_of(&wax, &pieces);
        assert_true(pieces > 0);
        for (uint32_t p = 0; p < pieces; p++) {
            lava_shape sh;
            if (lava_shape_measure(wax.vertices, wax.indices, wax.index_count, piece, p, &sh) != 0)
                continue;
            enclosed += sh.volume;
            float lo[3], hi[3];
            int pressed;
            /* A drop a few cells across has no shape to speak of; wax pressed on the glass
               is flattened there. */
            if (piece_box(&wax, piece, p, &s.theme.bottle, lo, hi, &pressed) < 50 || pressed)
                continue;
            double depth = (hi[2] - lo[2]) / (hi[0] - lo[0]);
            if (lo[1] < 2.0f) {
                pools++; /* on the bottom, flattened there: not an ellipsoid */
                pool_depth_min = fmin(pool_depth_min, depth);
            } else {
                free_blobs++;
                depth_min = fmin(depth_min, depth);
                depth_max = fmax(depth_max, depth);
                rough += sh.volume * sh.rms / sh.mean_radius;
                free_volume += sh.volume;
            }
        }
        volume += s.lamp.wax_volume;
        untrue += rep.groups_surfaced - rep.groups_volume_true;
        if (rep.volume_wax > 0.0)
            volume_off = fmax(volume_off, fabs(rep.volume_enclosed / rep.volume_wax - 1.0));
        free(piece);
    }
    print_message("box2d wax: free blobs %d, depth over width %.2f to %.2f, smoothness %.2f%% "
                  "(volume-weighted); pools %d, depth over width from %.2f; blobs within "
                  "%.1f%% of their wax (%u not solved), %.3f of it after pressing on the "
                  "glass\n", free_blobs, depth_min, depth_max, 100.0 * rough / free_volume,
                  pools, pool_depth_min, 100.0 * volume_off, untrue, enclosed / volume);
    assert_true(free_blobs >= 20);
    assert_true(pools >= 10);
    /* Wider than deep where a neighbour flattens a blob's side (contact), never much deeper:
       no ball far from its axis turned into a crescent. */
    assert_true(depth_min > 0.8 && depth_max < 1.6);
    assert_true(pool_depth_min > 0.6);
    /* Within 2x of the mesh backend's blobs (2.1% in make bench). */
    assert_true(rough / free_volume < 0.042);
    assert_int_equal(untrue, 0);
    /* A small blob is drawn at cells of half its radius (the 3D backends' a third): 10%. */
    assert_true(volume_off < 0.10);
    /* Wax pressed flat on the glass loses a little of what each blob was solved to. */
    assert_true(enclosed / volume > 0.85 && enclosed / volume < 1.05);
    lava_geometry_free(&wax);
    lava_surface_destroy(surface);
    lava_session_close(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_resting_blob_is_smooth_and_true_to_volume),
        cmocka_unit_test(test_blobs_in_contact_do_not_interpenetrate),
        cmocka_unit_test(test_small_drops_hold_their_wax),
        cmocka_unit_test(test_kept_level_needs_one_pass),
        cmocka_unit_test(test_default_lamp_keeps_its_volume),
        cmocka_unit_test(test_planar_wax_is_round),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
