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

/* One frame of the 600x900 view at 30 fps, as the program makes it: 1/30 s simulated, then the
   frame (*planar: the view's memory of facing a planar lamp). */
static void next_frame(lava_session *s, lava_camera *cam, int *planar, lava_demand *d)
{
    for (int i = 0; i < (int)lround(1.0 / 30.0 / LAVA_PHYSICS_STEP); i++)
        lava_session_step(s, LAVA_PHYSICS_STEP);
    lava_session_make_view_frame(s, cam, planar, 600, 900, 30.0, d, 1.0);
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
        next_frame(&s, &cam, &planar, &d);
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

/* The low level's coarse wax (500 particles) sheds drops of one or two particles, each
   surfaced on its own: sampled once a second from 50 to 100 s (seed 2, as the bench samples
   a long run: each call standing alone), every blob encloses its wax within 5%. With four
   Newton passes a group, a one-ball drop there came out at three times its wax. */
static void test_low_level_drops_hold_their_wax(void **state)
{
    (void)state;
    lava_session s;
    lava_session_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.quality = LAVA_QUALITY_LOW;
    cfg.seed = 2;
    char err[4096];
    if (lava_session_open(&s, &cfg, "astro", "particles", err, sizeof err) != 0)
        fail_msg("%s", err);
    lava_camera cam;
    lava_demand d;
    lava_session_camera(&s, 600, 900, &cam);
    lava_session_view_demand(&s, &cam, 600, 900, 30.0, &d);
    d.wants = LAVA_WANT_SURFACE;
    lava_surface *surface = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    double worst = 0.0;
    uint32_t groups = 0;
    for (int second = 1; second <= 100; second++) {
        for (int i = 0; i < (int)lround(1.0 / LAVA_PHYSICS_STEP); i++)
            lava_session_step(&s, LAVA_PHYSICS_STEP);
        if (second < 50)
            continue;
        lava_session_fill_frame(&s, &d);
        lava_surface_options so;
        lava_surface_report rep;
        lava_session_wax_into(&s, surface, &d, 1.0, 0, &g, &so, &rep);
        worst = fmax(worst, rep.volume_error_max);
        groups += rep.groups_volume_true;
    }
    print_message("low level, 50 to 100 s: %u blobs drawn at their volume, worst %.1f%%\n",
                  groups, 100.0 * worst);
    assert_true(groups > 100);
    if (!(worst < 0.05))
        fail_msg("a blob of the low level encloses %.0f%% more or less than its wax",
                 100.0 * worst);
    lava_geometry_free(&g);
    lava_surface_destroy(surface);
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

/* A frame's blobs' centroids by id, to tell which way each moves. */
typedef struct group_centre {
    uint32_t id;
    double c[3];
} group_centre;

static uint32_t group_centres(const lava_frame *f, group_centre *out, uint32_t max)
{
    uint32_t n = 0;
    for (uint32_t g = 0; g < f->group_count && n < max; g++) {
        const lava_metaball_group *gr = &f->groups[g];
        if (!gr->ball_count)
            continue;
        group_centre *o = &out[n++];
        o->id = gr->blob_id;
        o->c[0] = o->c[1] = o->c[2] = 0.0;
        for (uint32_t i = 0; i < gr->ball_count; i++) {
            o->c[0] += gr->balls[i].x / gr->ball_count;
            o->c[1] += gr->balls[i].y / gr->ball_count;
            o->c[2] += gr->balls[i].z / gr->ball_count;
        }
    }
    return n;
}

/* The vertical speed (cm/s over dt) of the blob whose centroid is nearest c, or NAN. */
static double speed_near(const group_centre *now, uint32_t n_now, const group_centre *before,
                         uint32_t n_before, const double c[3], double dt)
{
    const group_centre *best = NULL;
    double best_d2 = INFINITY;
    for (uint32_t i = 0; i < n_now; i++) {
        double d2 = 0;
        for (int k = 0; k < 3; k++)
            d2 += (now[i].c[k] - c[k]) * (now[i].c[k] - c[k]);
        if (d2 < best_d2) {
            best_d2 = d2;
            best = &now[i];
        }
    }
    for (uint32_t i = 0; best && i < n_before; i++)
        if (before[i].id == best->id)
            return (best->c[1] - before[i].c[1]) / dt;
    return NAN;
}

/* box2d's lamp (its wax all in the plane z = 0) as the program draws it, sampled every 5 s
   over 2 minutes: every blob about as deep as it is wide and smooth, the pool round too, and
   each blob enclosing its share of the lamp's wax. Drawn as a relief in the plane, the wax
   would be a few body radii deep whatever its width (a free blob 0.3 as deep as wide). Rising
   blobs are drawn out and falling ones squashed, as the liquid shapes them. */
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
    double aspect[2] = {0, 0}, aspect_volume[2] = {0, 0}; /* rising, falling */
    enum { MAX_GROUPS = 256 };
    static group_centre before[MAX_GROUPS], now[MAX_GROUPS];
    uint32_t n_before = 0, n_now = 0;
    const double speed_dt = 0.5;
    for (int frame = 1; frame <= 30 * 120; frame++) {
        next_frame(&s, &cam, &planar, &d);
        if (frame % 150 == 150 - (int)lround(30.0 * speed_dt))
            n_before = group_centres(&s.frame, before, MAX_GROUPS);
        if (frame % 150 != 0)
            continue;
        n_now = group_centres(&s.frame, now, MAX_GROUPS);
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
                double v = speed_near(now, n_now, before, n_before, sh.centre, speed_dt);
                if (isfinite(v) && fabs(v) > 0.3) {
                    aspect[v < 0] += sh.volume * sh.height / sh.width;
                    aspect_volume[v < 0] += sh.volume;
                }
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
    print_message("box2d wax: height over width rising %.2f, falling %.2f (volume-weighted)\n",
                  aspect[0] / aspect_volume[0], aspect[1] / aspect_volume[1]);
    assert_true(free_blobs >= 20);
    assert_true(pools >= 10);
    /* Wider than deep where a neighbour flattens a blob's side (contact), never much deeper:
       no ball far from its axis turned into a crescent. */
    assert_true(depth_min > 0.8 && depth_max < 1.6);
    assert_true(pool_depth_min > 0.6);
    /* The report's shape cue: drawn out rising, squashed falling. */
    assert_true(aspect_volume[0] > 0.0 && aspect_volume[1] > 0.0);
    assert_true(aspect[0] / aspect_volume[0] > 1.1);
    assert_true(aspect[1] / aspect_volume[1] < 0.95);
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

/* The highest crossing of the vertical line through (x, z) with the frame's meshes other than
   the one of blob `skip`, or -INFINITY where none crosses it. */
static double wax_top(const lava_frame *f, uint32_t skip, double x, double z)
{
    double top = -INFINITY;
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        const lava_mesh *me = &f->meshes[m];
        if (me->blob_id == skip)
            continue;
        for (uint32_t t = 0; t + 2 < me->index_count; t += 3) {
            const float *a = me->vertices[me->indices[t]].position,
                        *b = me->vertices[me->indices[t + 1]].position,
                        *c = me->vertices[me->indices[t + 2]].position;
            /* Barycentric coordinates of (x, z) in the triangle's shadow on the floor. */
            double d = (b[0] - a[0]) * (c[2] - a[2]) - (c[0] - a[0]) * (b[2] - a[2]);
            if (fabs(d) < 1e-12)
                continue;
            double u = ((x - a[0]) * (c[2] - a[2]) - (c[0] - a[0]) * (z - a[2])) / d;
            double v = ((b[0] - a[0]) * (z - a[2]) - (x - a[0]) * (b[2] - a[2])) / d;
            if (u < 0 || v < 0 || u + v > 1)
                continue;
            top = fmax(top, a[1] + u * (b[1] - a[1]) + v * (c[1] - a[1]));
        }
    }
    return top;
}

/* A copy of a frame's meshes (the backend reuses its arrays). */
typedef struct frame_copy {
    lava_frame frame;
    lava_mesh *meshes;
    lava_vertex *vertices;
    uint32_t *indices;
} frame_copy;

static void frame_copy_take(frame_copy *c, const lava_frame *f)
{
    size_t vertices = 0, indices = 0;
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        vertices += f->meshes[m].vertex_count;
        indices += f->meshes[m].index_count;
    }
    c->meshes = realloc(c->meshes, (f->mesh_count + 1) * sizeof *c->meshes);
    c->vertices = realloc(c->vertices, (vertices + 1) * sizeof *c->vertices);
    c->indices = realloc(c->indices, (indices + 1) * sizeof *c->indices);
    assert_true(c->meshes && c->vertices && c->indices);
    vertices = indices = 0;
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        const lava_mesh *me = &f->meshes[m];
        memcpy(c->vertices + vertices, me->vertices, me->vertex_count * sizeof *me->vertices);
        memcpy(c->indices + indices, me->indices, me->index_count * sizeof *me->indices);
        c->meshes[m] = *me;
        c->meshes[m].vertices = c->vertices + vertices;
        c->meshes[m].indices = c->indices + indices;
        vertices += me->vertex_count;
        indices += me->index_count;
    }
    memset(&c->frame, 0, sizeof c->frame);
    c->frame.meshes = c->meshes;
    c->frame.mesh_count = f->mesh_count;
}

/* The most (pixels) any vertex of me, one of f's meshes, stands above the rest of f's wax
   beneath it. */
static double stands_out(const lava_frame *f, const lava_mesh *me, const lava_camera *cam)
{
    double most = 0.0;
    for (uint32_t i = 0; i < me->vertex_count; i++) {
        const float *v = me->vertices[i].position;
        double top = wax_top(f, me->blob_id, v[0], v[2]);
        if (!(v[1] > top))
            continue; /* inside or under the wax */
        float under[3] = {v[0], (float)top, v[2]}, ux, uy, px, py;
        assert_int_equal(lava_camera_project(cam, v, 600, 900, &px, &py), 0);
        assert_int_equal(lava_camera_project(cam, under, 600, 900, &ux, &uy), 0);
        most = fmax(most, hypot(px - ux, py - uy));
    }
    return most;
}

/* How far (pixels of a 600x900 view) a newborn mesh blob stands out of the wax it grows from
   in its first frame (the height of its vertices above the rest of the wax beneath them), and
   the most any of its vertices' motion changes from one frame to the next while it grows
   (|p(t+1) - 2 p(t) + p(t-1)|), and how far a blob melting back stood out in its last frame:
   over 4 simulated minutes of the default lamp with the mesh backend, all within 2 px. A blob
   that appeared whole above the pool, or vanished from on it, would jump by its height. */
static void test_mesh_birth_without_a_jump(void **state)
{
    (void)state;
    lava_session s;
    lava_camera cam;
    lava_demand d;
    open_lamp("mesh", &s, &cam, &d);
    enum { MAX_IDS = 1024, MAX_VERTICES = 4096 };
    uint32_t known[MAX_IDS], known_count = 0, growing = UINT32_MAX, grown_frames = 0;
    static float last[MAX_VERTICES][2], before[MAX_VERTICES][2];
    uint32_t last_count = 0;
    int planar = 0, births = 0, melts = 0;
    double pop_max = 0.0, jump_max = 0.0, vanish_max = 0.0;
    frame_copy prev;
    memset(&prev, 0, sizeof prev);
    for (int frame = 1; frame <= 30 * 240; frame++) {
        next_frame(&s, &cam, &planar, &d);
        const lava_frame *f = &s.frame;
        for (uint32_t m = 0; m < f->mesh_count; m++) {
            const lava_mesh *me = &f->meshes[m];
            uint32_t k = 0;
            while (k < known_count && known[k] != me->blob_id)
                k++;
            if (k < known_count && me->blob_id != growing)
                continue;
            assert_true(me->vertex_count <= MAX_VERTICES);
            float px[MAX_VERTICES][2];
            for (uint32_t i = 0; i < me->vertex_count; i++)
                assert_int_equal(lava_camera_project(&cam, me->vertices[i].position, 600, 900,
                                                     &px[i][0], &px[i][1]), 0);
            if (k == known_count) {
                if (known_count < MAX_IDS)
                    known[known_count++] = me->blob_id;
                if (frame == 1)
                    continue; /* the lamp's first wax */
                births++;
                pop_max = fmax(pop_max, stands_out(f, me, &cam));
                growing = me->blob_id;
                grown_frames = 0;
            } else if (me->vertex_count == last_count) {
                /* A jump is a change in how a vertex moves, not the motion itself: a blob
                   rising at 4 cm/s moves 2.5 px a frame. */
                for (uint32_t i = 0; i < me->vertex_count && grown_frames > 1; i++)
                    jump_max = fmax(jump_max, hypot(px[i][0] - 2 * last[i][0] + before[i][0],
                                                    px[i][1] - 2 * last[i][1] + before[i][1]));
                memcpy(before, last, me->vertex_count * sizeof px[0]);
            }
            memcpy(last, px, me->vertex_count * sizeof px[0]);
            last_count = me->vertex_count;
            if (++grown_frames > 90) /* LAVA_MH_GROW_TIME */
                growing = UINT32_MAX;
        }
        /* A blob gone since the last frame melted into the pool: what it showed then. */
        for (uint32_t m = 0; m < prev.frame.mesh_count; m++) {
            uint32_t k = 0;
            while (k < f->mesh_count && f->meshes[k].blob_id != prev.meshes[m].blob_id)
                k++;
            if (k == f->mesh_count) {
                melts++;
                vanish_max = fmax(vanish_max, stands_out(&prev.frame, &prev.meshes[m], &cam));
            }
        }
        frame_copy_take(&prev, f);
    }
    print_message("mesh births %d: stands out of the pool by %.2f px at first; while it grows "
                  "its vertices' motion changes by %.2f px a frame at most; %d melted back, "
                  "standing out by %.2f px when they went (600x900)\n", births, pop_max,
                  jump_max, melts, vanish_max);
    assert_true(births >= 5);
    assert_true(pop_max <= 2.0);
    assert_true(jump_max <= 2.0);
    assert_true(melts >= 5);
    assert_true(vanish_max <= 2.0);
    free(prev.meshes);
    free(prev.vertices);
    free(prev.indices);
    lava_session_close(&s);
}

/* The wax's support is the wider of 2.4 balls and 0.46 cbrt(wax volume): the default level's
   own (1500 particles in 155 cm^3, balls of 2.2 spacings) is the wider, high's 4000 get the
   floor, so their surface is as smooth as the default's, and ultra's 10000 are held at the
   extractor's widest, 4 balls (2.2 cm against the floor's 2.5). */
static void test_wax_support_never_narrower_than_the_wax(void **state)
{
    (void)state;
    const double volume = 155.0, floor_cm = LAVA_SESSION_WAX_SCALE * cbrt(volume);
    double medium = 2.2 * cbrt(volume / 1500.0);
    assert_true(fabs(lava_session_wax_support(medium, volume) - LAVA_SESSION_WAX_SUPPORT) < 1e-12);
    double high = 2.2 * cbrt(volume / 4000.0);
    assert_true(lava_session_wax_support(high, volume) > LAVA_SESSION_WAX_SUPPORT);
    assert_true(fabs(lava_session_wax_support(high, volume) * high - floor_cm) < 1e-9);
    double ultra = 2.2 * cbrt(volume / 10000.0);
    assert_true(lava_session_wax_support(ultra, volume) == LAVA_SURFACE_MAX_SUPPORT_SCALE);
    assert_true(LAVA_SURFACE_MAX_SUPPORT_SCALE * ultra < floor_cm);
    assert_true(lava_session_wax_support(0.0, volume) == LAVA_SESSION_WAX_SUPPORT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_resting_blob_is_smooth_and_true_to_volume),
        cmocka_unit_test(test_wax_support_never_narrower_than_the_wax),
        cmocka_unit_test(test_blobs_in_contact_do_not_interpenetrate),
        cmocka_unit_test(test_small_drops_hold_their_wax),
        cmocka_unit_test(test_kept_level_needs_one_pass),
        cmocka_unit_test(test_default_lamp_keeps_its_volume),
        cmocka_unit_test(test_low_level_drops_hold_their_wax),
        cmocka_unit_test(test_planar_wax_is_round),
        cmocka_unit_test(test_mesh_birth_without_a_jump),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
