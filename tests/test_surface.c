/* Isosurface extractor: kernel gradient, closed outward-wound meshes, volume of a lone ball,
   touching blobs kept apart, cost that follows the surface, clamping, caps and bad input. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "surface.h"

#define PI 3.14159265358979323846

/* ---- Mesh helpers ------------------------------------------------------------------------ */

typedef struct mesh_info {
    uint32_t triangles;
    uint32_t components;  /* connected pieces (vertices joined by triangle edges) */
    int closed;           /* every directed edge once, and its reverse once */
    double volume;        /* divergence theorem over all triangles */
} mesh_info;

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static uint32_t uf_find(uint32_t *parent, uint32_t v)
{
    while (parent[v] != v) {
        parent[v] = parent[parent[v]];
        v = parent[v];
    }
    return v;
}

static double tri_volume(const lava_geometry *g, uint32_t t)
{
    const float *a = g->vertices[g->indices[3 * t]].position;
    const float *b = g->vertices[g->indices[3 * t + 1]].position;
    const float *c = g->vertices[g->indices[3 * t + 2]].position;
    return ((double)a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1]) -
            (double)a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0]) +
            (double)a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0])) / 6.0;
}

/* Component label (union-find root) of every vertex; caller frees. */
static uint32_t *label_vertices(const lava_geometry *g)
{
    uint32_t *parent = malloc(sizeof *parent * (g->vertex_count + 1));
    assert_non_null(parent);
    for (uint32_t v = 0; v < g->vertex_count; v++)
        parent[v] = v;
    for (uint32_t i = 0; i < g->index_count; i += 3)
        for (int k = 0; k < 2; k++) {
            uint32_t a = uf_find(parent, g->indices[i + k]);
            uint32_t b = uf_find(parent, g->indices[i + k + 1]);
            parent[a] = b;
        }
    for (uint32_t v = 0; v < g->vertex_count; v++)
        parent[v] = uf_find(parent, v);
    return parent;
}

static mesh_info inspect(const lava_geometry *g)
{
    mesh_info m = {0};
    assert_int_equal(g->index_count % 3, 0);
    m.triangles = g->index_count / 3;
    for (uint32_t i = 0; i < g->index_count; i++)
        assert_true(g->indices[i] < g->vertex_count);
    for (uint32_t v = 0; v < g->vertex_count; v++) {
        const lava_vertex *x = &g->vertices[v];
        for (int c = 0; c < 3; c++) {
            assert_true(isfinite(x->position[c]));
            assert_true(isfinite(x->normal[c]));
        }
        assert_true(x->temperature >= 0.0f && x->temperature <= 1.0f);
        double len = sqrt((double)x->normal[0] * x->normal[0] + (double)x->normal[1] * x->normal[1] +
                          (double)x->normal[2] * x->normal[2]);
        assert_true(fabs(len - 1.0) < 1e-4);
    }
    /* Directed edges sorted: a closed, consistently wound mesh has each exactly once, and
       the reverse of each exactly once. */
    uint64_t *e = malloc(sizeof *e * (g->index_count + 1));
    assert_non_null(e);
    for (uint32_t i = 0; i < g->index_count; i += 3)
        for (int k = 0; k < 3; k++) {
            uint32_t a = g->indices[i + k], b = g->indices[i + (k + 1) % 3];
            assert_true(a != b);
            e[i + k] = (uint64_t)a << 32 | b;
        }
    qsort(e, g->index_count, sizeof *e, cmp_u64);
    m.closed = 1;
    for (uint32_t i = 0; i < g->index_count; i++) {
        if (i > 0 && e[i] == e[i - 1])
            m.closed = 0;
        uint64_t rev = (e[i] & 0xFFFFFFFFu) << 32 | e[i] >> 32;
        if (!bsearch(&rev, e, g->index_count, sizeof *e, cmp_u64))
            m.closed = 0;
    }
    free(e);
    uint32_t *label = label_vertices(g);
    char *used = calloc(g->vertex_count + 1, 1);
    assert_non_null(used);
    for (uint32_t i = 0; i < g->index_count; i++)
        used[g->indices[i]] = 1;
    for (uint32_t v = 0; v < g->vertex_count; v++)
        if (used[v] && label[v] == v)
            m.components++;
    free(used);
    free(label);
    for (uint32_t t = 0; t < m.triangles; t++)
        m.volume += tri_volume(g, t);
    return m;
}

/* Triangle i/3 of g: twice its area, and the cosine-like dot of its geometric normal with
   the sum of its vertex normals (positive: wound the way its normals point). */
static double facet_facing(const lava_geometry *g, uint32_t i, double *area2)
{
    const lava_vertex *a = &g->vertices[g->indices[i]], *b = &g->vertices[g->indices[i + 1]],
                      *c = &g->vertices[g->indices[i + 2]];
    double u[3], v[3], n[3], s[3];
    for (int k = 0; k < 3; k++) {
        u[k] = (double)b->position[k] - a->position[k];
        v[k] = (double)c->position[k] - a->position[k];
        s[k] = (double)a->normal[k] + b->normal[k] + c->normal[k];
    }
    n[0] = u[1] * v[2] - u[2] * v[1];
    n[1] = u[2] * v[0] - u[0] * v[2];
    n[2] = u[0] * v[1] - u[1] * v[0];
    *area2 = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    return *area2 > 0.0 ? (n[0] * s[0] + n[1] * s[1] + n[2] * s[2]) / *area2 : 0.0;
}

/* Every triangle with real area has its geometric normal along its vertex normals. */
static void assert_windings_agree(const lava_geometry *g)
{
    for (uint32_t i = 0; i < g->index_count; i += 3) {
        double area2, d = facet_facing(g, i, &area2);
        if (area2 < 1e-7)
            continue; /* a sliver whose vertices all but coincide has no direction to check */
        if (!(d > 0.0))
            fail_msg("triangle %u (vertices %u %u %u) wound inward (dot %g)", i / 3,
                     g->indices[i], g->indices[i + 1], g->indices[i + 2], d);
    }
}

static lava_ball ball(double x, double y, double z, double r, double t)
{
    lava_ball b = {(float)x, (float)y, (float)z, (float)r, (float)t};
    return b;
}

static lava_surface_report build(lava_surface *s, const lava_metaball_group *g, uint32_t n,
                                 const lava_surface_options *o, lava_geometry *geo)
{
    lava_surface_report r;
    assert_int_equal(lava_surface_build(s, g, n, o, geo, &r), 0);
    assert_int_equal(r.triangles * 3u, geo->index_count);
    assert_int_equal(r.vertices, geo->vertex_count);
    return r;
}

static double frand(unsigned *seed)
{
    *seed = *seed * 1103515245u + 12345u;
    return ((*seed >> 8) & 0xFFFFFF) / (double)0x1000000;
}

/* ---- The kernel ---------------------------------------------------------------------------- */

static void test_gradient_matches_finite_differences(void **state)
{
    (void)state;
    lava_ball b[3] = {ball(0.0, 1.0, 0.0, 1.0, 0.2), ball(0.7, 1.2, -0.1, 0.8, 0.9),
                      ball(-0.3, 0.5, 0.4, 1.3, 0.5)};
    const double pts[][3] = {{0.1, 1.0, 0.05}, {0.5, 1.1, 0.0},  {-0.6, 0.4, 0.3},
                             {0.3, 1.6, -0.2}, {1.3, 1.2, -0.1}, {-1.2, 0.6, 0.9},
                             {0.0, 0.0, 0.0},  {0.35, 0.8, 0.2}};
    for (double w = 0.5; w <= 1.0; w += 0.5)
        for (size_t i = 0; i < sizeof pts / sizeof pts[0]; i++) {
            double g[3], fd[3], t;
            double f = lava_surface_field(b, 3, w, pts[i], g, &t);
            assert_true(f > 0.0);
            for (int c = 0; c < 3; c++) {
                const double hstep = 1e-5;
                double p1[3] = {pts[i][0], pts[i][1], pts[i][2]}, p0[3];
                memcpy(p0, p1, sizeof p0);
                p1[c] += hstep;
                p0[c] -= hstep;
                fd[c] = (lava_surface_field(b, 3, w, p1, NULL, NULL) -
                         lava_surface_field(b, 3, w, p0, NULL, NULL)) / (2 * hstep);
                if (fabs(g[c] - fd[c]) > 1e-6 * (1.0 + fabs(g[c])))
                    fail_msg("point %zu axis %d: gradient %.9g, finite difference %.9g", i, c,
                             g[c], fd[c]);
            }
            assert_true(t >= 0.2 && t <= 0.9);
        }
    /* Compact support: exactly zero, with zero gradient, beyond every ball. */
    const double far[3] = {3.0, 1.0, 0.0};
    double g[3] = {1, 1, 1}, t = 1;
    assert_true(lava_surface_field(b, 3, 1.0, far, g, &t) == 0.0);
    assert_true(g[0] == 0.0 && g[1] == 0.0 && g[2] == 0.0 && t == 0.0);
    /* The peak of a lone ball is its weight; where only one ball reaches, its temperature. */
    const double c0[3] = {0.0, 1.0, 0.0};
    assert_true(fabs(lava_surface_field(b, 1, 0.7, c0, NULL, &t) - 0.7) < 1e-12);
    assert_true(fabs(t - 0.2) < 1e-6);
    const double only_c[3] = {-1.5, 0.5, 0.4}; /* inside ball 2's support only */
    lava_surface_field(b, 3, 1.0, only_c, NULL, &t);
    assert_true(fabs(t - 0.5) < 1e-6);
}

static void test_iso_radius_is_where_the_field_meets_the_threshold(void **state)
{
    (void)state;
    double r = lava_surface_iso_radius(1.0, 0.5, 1.0);
    assert_true(fabs(r - sqrt(1.0 - cbrt(0.5))) < 1e-12);
    lava_ball b = ball(0, 0, 0, 2.0, 0);
    for (double w = 0.6; w <= 1.0; w += 0.2) {
        double ri = lava_surface_iso_radius(2.0, 0.5, w);
        const double p[3] = {ri, 0.0, 0.0};
        assert_true(fabs(lava_surface_field(&b, 1, w, p, NULL, NULL) - 0.5) < 1e-9);
    }
    assert_true(lava_surface_iso_radius(2.0, 0.5, 0.5) == 0.0); /* peak never above it */
    assert_true(lava_surface_iso_radius(-1.0, 0.5, 1.0) == 0.0);
    assert_true(lava_surface_iso_radius(NAN, 0.5, 1.0) == 0.0);
}

/* ---- One ball ------------------------------------------------------------------------------ */

static void test_single_ball_volume_closed_and_outward(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    assert_non_null(s);
    lava_geometry geo = {0};
    /* Support 2.5 cm: the iso-sphere at the default threshold 0.5 has r = 1.1355 cm, about
       4.5 default cells (0.25 cm). */
    const double R = 2.5, T = LAVA_SURFACE_DEFAULT_THRESHOLD;
    const double ri = R * sqrt(1.0 - cbrt(T));
    const double centres[][3] = {{0.0, 5.0, 0.0}, {0.123, 7.37, -0.41}, {-3.31, 12.05, 2.77}};
    for (size_t k = 0; k < 3; k++) {
        const double *c = centres[k];
        lava_ball b = ball(c[0], c[1], c[2], R, 0.3);
        lava_metaball_group grp = {&b, 1, 7};
        lava_surface_report r = build(s, &grp, 1, NULL, &geo);
        assert_int_equal(r.flags, 0);
        assert_true(r.cell_size == LAVA_SURFACE_DEFAULT_CELL);
        assert_int_equal(r.groups_surfaced, 1);
        assert_int_equal(r.balls_used, 1);
        mesh_info m = inspect(&geo);
        assert_true(m.closed);
        assert_int_equal(m.components, 1);
        double exact = 4.0 / 3.0 * PI * ri * ri * ri;
        double err = m.volume / exact - 1.0;
        if (fabs(err) > 0.02)
            fail_msg("centre %zu: volume %.5f, iso-sphere %.5f (%+.2f%%)", k, m.volume, exact,
                     100 * err);
        for (uint32_t v = 0; v < geo.vertex_count; v++) {
            const lava_vertex *x = &geo.vertices[v];
            double d[3] = {x->position[0] - c[0], x->position[1] - c[1], x->position[2] - c[2]};
            double len = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            double dot = (d[0] * x->normal[0] + d[1] * x->normal[1] + d[2] * x->normal[2]) / len;
            assert_true(dot > 0.0);   /* outward */
            if (!(dot > 0.9999)) /* and the sphere's own normal, from the gradient */
                fail_msg("vertex %u at r = %g: normal off the radius (cos %g)", v, len, dot);
            assert_true(fabs(len - ri) < 0.005 * ri); /* on the surface, not just near it */
            assert_true(fabs(x->temperature - 0.3f) < 1e-5);
        }
        assert_windings_agree(&geo);
    }
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- Many balls in one blob ---------------------------------------------------------------- */

static void test_cluster_closed_wound_outward_on_the_field(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    unsigned seed = 12345;
    lava_ball b[80];
    for (int i = 0; i < 80; i++)
        b[i] = ball(2.0 * frand(&seed) - 1.0, 6.0 + 3.0 * frand(&seed), 2.0 * frand(&seed) - 1.0,
                    0.6 + 0.6 * frand(&seed), frand(&seed));
    lava_metaball_group grp = {b, 80, 1};
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = 0.15;
    build(s, &grp, 1, &o, &geo);
    mesh_info m = inspect(&geo);
    assert_true(m.triangles > 1000);
    assert_true(m.closed);
    assert_true(m.volume > 0.0);
    assert_windings_agree(&geo);
    for (uint32_t v = 0; v < geo.vertex_count; v++) {
        const lava_vertex *x = &geo.vertices[v];
        const double p[3] = {x->position[0], x->position[1], x->position[2]};
        double g[3], t;
        double f = lava_surface_field(b, 80, 1.0, p, g, &t);
        double gl = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
        /* Within a tenth of a cell of the true surface, by the first-order distance. */
        if (!(fabs(f - 0.5) / gl < 0.1 * o.cell_size))
            fail_msg("vertex %u: field %g off the threshold by %g cm", v, f, fabs(f - 0.5) / gl);
        double dot = -(g[0] * x->normal[0] + g[1] * x->normal[1] + g[2] * x->normal[2]) / gl;
        if (!(dot > 0.98))
            fail_msg("vertex %u: normal off the gradient (cos %g)", v, dot);
        assert_true(fabs(x->temperature - t) < 0.02);
    }
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* Sparse clusters of small balls at coarse and fine cells: many faces whose inside corners lie
   on one diagonal (the cases marching cubes must decide alike in both cells), thin necks and
   pinch points. Every mesh stays closed; facets against their normals stay rare. */
static void test_saddles_stay_closed(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    unsigned seed = 777;
    const double cells[] = {0.12, 0.2, 0.33, 0.5};
    int split_scenes = 0, inward_total = 0, triangles_total = 0;
    for (int scene = 0; scene < 24; scene++) {
        lava_ball b[40];
        int n = 5 + scene % 36;
        for (int i = 0; i < n; i++)
            b[i] = ball(3.0 * frand(&seed) - 1.5, 5.0 + 3.0 * frand(&seed),
                        3.0 * frand(&seed) - 1.5, 0.35 + 0.5 * frand(&seed), frand(&seed));
        lava_metaball_group grp = {b, (uint32_t)n, 1};
        lava_surface_options o = lava_surface_options_default();
        o.cell_size = cells[scene % 4];
        build(s, &grp, 1, &o, &geo);
        mesh_info m = inspect(&geo);
        if (m.triangles == 0)
            continue;
        split_scenes += m.components > 1;
        if (!m.closed)
            fail_msg("scene %d (%d balls, cell %g): the mesh is not closed", scene, n,
                     o.cell_size);
        assert_true(m.volume > 0.0);
        int inward = 0;
        for (uint32_t i = 0; i < geo.index_count; i += 3) {
            double area2, d = facet_facing(&geo, i, &area2);
            if (d <= 0.0 && area2 > 0.02 * o.cell_size * o.cell_size)
                inward++;
        }
        inward_total += inward;
        triangles_total += m.triangles;
    }
    /* At cells as large as the balls, a facet across a pinch may face against its vertices'
       normals (the tetrahedral extractor had as many): rare, never a hole. */
    if (!(inward_total * 500 < triangles_total))
        fail_msg("%d of %d triangles face against their normals", inward_total, triangles_total);
    /* Scattered small balls: some scenes come apart into several pieces (pinched necks). */
    assert_true(split_scenes > 0);
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- Two blobs that touch ------------------------------------------------------------------ */

static void test_touching_blobs_stay_two_surfaces(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0}, alone = {0};
    const double h = LAVA_SURFACE_DEFAULT_CELL, T = 0.5;
    /* Blob A: two balls side by side (one merged peanut). Blob B: one ball whose iso-sphere
       touches A's surface at A's +x end. */
    lava_ball a[2] = {ball(-1.0, 5.0, 0.0, 2.0, 0.1), ball(0.0, 5.0, 0.0, 2.0, 0.1)};
    double lo = 0.0, hi = 2.0; /* A's +x extent on the axis, by bisection */
    for (int i = 0; i < 60; i++) {
        double mid = 0.5 * (lo + hi);
        const double p[3] = {mid, 5.0, 0.0};
        if (lava_surface_field(a, 2, 1.0, p, NULL, NULL) > T)
            lo = mid;
        else
            hi = mid;
    }
    const double rb = lava_surface_iso_radius(2.0, T, 1.0);
    const double cb[3] = {lo + rb, 5.0, 0.0};
    lava_ball bb = ball(cb[0], cb[1], cb[2], 2.0, 0.9);
    lava_metaball_group g[2] = {{a, 2, 1}, {&bb, 1, 2}};

    lava_surface_report r = build(s, g, 2, NULL, &geo);
    assert_int_equal(r.groups_surfaced, 2);
    mesh_info m = inspect(&geo);
    assert_true(m.closed);
    assert_int_equal(m.components, 2);

    /* A's part of the output is exactly what A gives on its own: B changes nothing in it. */
    build(s, g, 1, NULL, &alone);
    assert_true(alone.vertex_count < geo.vertex_count);
    assert_memory_equal(alone.vertices, geo.vertices, alone.vertex_count * sizeof(lava_vertex));
    assert_memory_equal(alone.indices, geo.indices, alone.index_count * sizeof(uint32_t));
    uint32_t *label = label_vertices(&geo);
    for (uint32_t v = 0; v < geo.vertex_count; v++) {
        const lava_vertex *x = &geo.vertices[v];
        const double p[3] = {x->position[0], x->position[1], x->position[2]};
        if (v < alone.vertex_count) {
            /* A's vertices: none inside B's sphere by more than a cell. */
            assert_int_equal(label[v], label[0]);
            double d = sqrt((p[0] - cb[0]) * (p[0] - cb[0]) + (p[1] - cb[1]) * (p[1] - cb[1]) +
                            (p[2] - cb[2]) * (p[2] - cb[2]));
            assert_true(d > rb - h);
            assert_true(fabs(x->temperature - 0.1f) < 1e-5);
        } else {
            /* B's vertices: none inside A by more than a cell (first-order depth). */
            assert_true(label[v] != label[0]);
            double gr[3];
            double f = lava_surface_field(a, 2, 1.0, p, gr, NULL);
            double gl = sqrt(gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2]);
            assert_true(f <= T || (f - T) / gl < h);
            assert_true(fabs(x->temperature - 0.9f) < 1e-5);
        }
    }
    free(label);

    /* The same three balls in one group do merge: the separation comes from the grouping. */
    lava_ball all[3] = {a[0], a[1], bb};
    lava_metaball_group one = {all, 3, 1};
    build(s, &one, 1, NULL, &geo);
    m = inspect(&geo);
    assert_true(m.closed);
    assert_int_equal(m.components, 1);
    lava_geometry_free(&geo);
    lava_geometry_free(&alone);
    lava_surface_destroy(s);
}

/* ---- Cost follows the surface ------------------------------------------------------------------ */

static void test_cost_grows_with_area_not_volume(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    /* Balls whose surfaces span several 8-cell bricks (iso radii 3.6 and 7.3 cm): the work
       goes brick by brick along the surface. */
    lava_ball small = ball(0.0, 10.0, 0.0, 8.0, 0.5), big = ball(0.0, 10.0, 0.0, 16.0, 0.5);
    lava_metaball_group gs = {&small, 1, 1}, gb = {&big, 1, 1};
    lava_surface_report rs = build(s, &gs, 1, NULL, &geo);
    lava_surface_report rb = build(s, &gb, 1, NULL, &geo);
    double ratio = (double)rb.cells_visited / rs.cells_visited;
    double tri_ratio = (double)rb.triangles / rs.triangles;
    if (!(ratio < 6.0 && ratio > 3.0))
        fail_msg("radius x2 visited %.2fx the cells (%llu vs %llu)", ratio,
                 (unsigned long long)rb.cells_visited, (unsigned long long)rs.cells_visited);
    assert_true(tri_ratio > 3.5 && tri_ratio < 4.5);
    assert_true((double)rb.field_samples / rs.field_samples < 6.0);

    /* Two small balls 30 cm apart in one group cost twice one ball, not the box between. */
    lava_ball pair[2] = {small, ball(0.0, 50.0, 25.0, 8.0, 0.5)};
    lava_metaball_group gp = {pair, 2, 1};
    lava_surface_report rp = build(s, &gp, 1, NULL, &geo);
    if (!(rp.cells_visited < 2.5 * rs.cells_visited))
        fail_msg("two balls visited %llu cells, one %llu", (unsigned long long)rp.cells_visited,
                 (unsigned long long)rs.cells_visited);
    assert_int_equal(rp.triangles, 2 * rs.triangles);
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- Visible range ----------------------------------------------------------------------------- */

static void test_y_range(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    lava_ball b = ball(0.0, 10.0, 0.0, 2.0, 0.5);
    lava_metaball_group g = {&b, 1, 1};
    lava_surface_options o = lava_surface_options_default();
    o.y_min = 0.0;
    o.y_max = 5.0; /* the ball's support ends at y = 8 */
    lava_surface_report r = build(s, &g, 1, &o, &geo);
    assert_int_equal(r.triangles, 0);
    assert_int_equal(geo.vertex_count, 0);
    assert_int_equal(r.groups_skipped, 1);

    /* Only the top half: every vertex in a visible cell, and about half the triangles. */
    lava_surface_report full = build(s, &g, 1, NULL, &geo);
    o.y_min = 10.0;
    o.y_max = 30.0;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.triangles > full.triangles / 3 && r.triangles < 2 * full.triangles / 3);
    for (uint32_t v = 0; v < geo.vertex_count; v++)
        assert_true(geo.vertices[v].position[1] >= 10.0f - (float)r.cell_size);

    /* A ball centred below the range that pokes into it is still found. */
    o.y_min = 10.7;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.triangles > 0);
    for (uint32_t v = 0; v < geo.vertex_count; v++)
        assert_true(geo.vertices[v].position[1] >= 10.7f - (float)r.cell_size);

    /* An empty range (y_min > y_max) surfaces nothing. */
    o.y_min = 12.0;
    o.y_max = 8.0;
    r = build(s, &g, 1, &o, &geo);
    assert_int_equal(r.triangles, 0);
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- Clamping and caps ------------------------------------------------------------------------- */

static void test_cell_size_clamped_and_reported(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    lava_ball b = ball(0.0, 10.0, 0.0, 1.0, 0.5);
    lava_metaball_group g = {&b, 1, 1};
    lava_surface_options o = lava_surface_options_default();

    o.cell_size = 1e-6; /* would be ~10^16 cells */
    lava_surface_report r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CELL_CLAMPED);
    assert_true(r.cell_size == LAVA_SURFACE_DEFAULT_MIN_CELL);
    assert_true(r.triangles > 0);

    o.cell_size = 50.0;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CELL_CLAMPED);
    assert_true(r.cell_size == LAVA_SURFACE_DEFAULT_MAX_CELL);

    o.cell_size = NAN;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CELL_CLAMPED);
    assert_true(r.cell_size == LAVA_SURFACE_DEFAULT_CELL);

    o.cell_size = 0.3;
    r = build(s, &g, 1, &o, &geo);
    assert_int_equal(r.flags, 0);
    assert_true(r.cell_size == 0.3);

    /* Bounds themselves stay inside the hard bounds; reversed bounds are put in order. */
    o.min_cell = 0.0;
    o.max_cell = 1e9;
    o.cell_size = 1e-9;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_BOUNDS_CLAMPED);
    assert_true(r.flags & LAVA_SURFACE_CELL_CLAMPED);
    assert_true(r.cell_size == LAVA_SURFACE_HARD_MIN_CELL);
    o.min_cell = 0.5;
    o.max_cell = 0.2;
    o.cell_size = 0.3;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_BOUNDS_CLAMPED);
    assert_true(r.cell_size == 0.3);

    o = lava_surface_options_default();
    o.threshold = -1.0;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_THRESHOLD_CLAMPED);
    assert_true(r.threshold > 0.0);
    o.threshold = NAN;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_THRESHOLD_CLAMPED);
    assert_true(r.threshold == LAVA_SURFACE_DEFAULT_THRESHOLD);
    o.threshold = 0.5;
    o.y_min = NAN; /* read as no lower bound */
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_OPTIONS_CLAMPED);
    assert_true(r.triangles > 0);
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

static void test_caps_bound_the_work(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    lava_ball b = ball(0.0, 10.0, 0.0, 2.0, 0.5);
    lava_metaball_group g = {&b, 1, 1};
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = LAVA_SURFACE_DEFAULT_MIN_CELL; /* tens of thousands of triangles uncapped */
    lava_surface_report full = build(s, &g, 1, &o, &geo);
    assert_true(full.triangles > 10000);
    assert_int_equal(full.flags, 0);

    o.max_triangles = 100;
    lava_surface_report r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CAP_TRIANGLES);
    assert_true(r.triangles <= 100 && r.triangles > 80);
    assert_true(geo.vertex_count < 200);

    o.max_triangles = 0; /* default */
    o.max_cells = 50;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CAP_CELLS);
    assert_true(r.cells_visited <= 50);
    assert_true(r.triangles < full.triangles / 10);

    /* Scattered balls, each in field bricks of its own: the cells cap bounds the bricks
       too (max_cells / 256 + 64 of them), so scratch memory stays bounded. */
    lava_ball *many = malloc(2000 * sizeof *many);
    assert_non_null(many);
    for (int i = 0; i < 2000; i++)
        many[i] = ball(-50.0 + 5.0 * (i % 20), 5.0 * ((i / 20) % 10), -50.0 + 5.0 * (i / 200),
                       1.0, 0.5);
    lava_metaball_group gm = {many, 2000, 1};
    o.max_cells = 25600;
    r = build(s, &gm, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CAP_CELLS);
    assert_true(r.field_samples <= (25600 / 256 + 64) * 512);
    assert_true(r.triangles > 0 && r.triangles < 2000 * 200);
    free(many);

    /* Caps stop the whole call: later groups are not surfaced either. */
    lava_ball two[2] = {b, ball(10.0, 10.0, 0.0, 2.0, 0.5)};
    lava_metaball_group gg[2] = {{&two[0], 1, 1}, {&two[1], 1, 2}};
    o.max_cells = 0;
    o.max_triangles = full.triangles + 10;
    r = build(s, gg, 2, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_CAP_TRIANGLES);
    assert_true(r.triangles <= full.triangles + 10);
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- Bad input ----------------------------------------------------------------------------- */

static void test_bad_balls_and_groups_are_skipped(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0}, ref = {0};
    lava_ball good = ball(1.0, 8.0, -1.0, 1.5, 0.4);
    lava_ball mixed[8] = {
        good,
        ball(NAN, 8.0, 0.0, 1.0, 0.5),
        ball(0.0, INFINITY, 0.0, 1.0, 0.5),
        ball(0.0, 8.0, 0.0, NAN, 0.5),
        ball(0.0, 8.0, 0.0, -1.0, 0.5),
        ball(0.0, 8.0, 0.0, 1e30, 0.5),
        ball(1e20, 8.0, 0.0, 1.0, 0.5),
        ball(0.0, 8.0, 0.0, 0.0, 0.5),
    };
    lava_metaball_group g[5] = {
        {NULL, 0, 1},      /* zero balls */
        {NULL, 12, 2},     /* balls missing */
        {mixed, 0, 3},     /* count zero */
        {mixed + 1, 7, 4}, /* nothing usable */
        {mixed, 8, 5},     /* one good ball among bad ones */
    };
    lava_surface_report r = build(s, g, 5, NULL, &geo);
    assert_int_equal(r.groups_surfaced, 1);
    assert_int_equal(r.groups_skipped, 4);
    assert_int_equal(r.balls_used, 1);
    assert_int_equal(r.balls_skipped, 14);
    mesh_info m = inspect(&geo); /* also: every float finite */
    assert_true(m.closed);
    assert_int_equal(m.components, 1);
    lava_metaball_group only = {&good, 1, 5};
    build(s, &only, 1, NULL, &ref);
    assert_int_equal(ref.vertex_count, geo.vertex_count);
    assert_memory_equal(ref.vertices, geo.vertices, ref.vertex_count * sizeof(lava_vertex));

    /* A bad temperature is clamped, never passed on. */
    lava_ball hot = ball(0.0, 8.0, 0.0, 1.5, NAN);
    lava_metaball_group gh = {&hot, 1, 1};
    build(s, &gh, 1, NULL, &geo);
    assert_true(geo.vertex_count > 0);
    for (uint32_t v = 0; v < geo.vertex_count; v++)
        assert_true(geo.vertices[v].temperature == 0.0f);

    /* Coincident balls are fine. */
    lava_ball same[50];
    for (int i = 0; i < 50; i++)
        same[i] = good;
    lava_metaball_group gs = {same, 50, 1};
    build(s, &gs, 1, NULL, &geo);
    m = inspect(&geo);
    assert_true(m.closed && m.triangles > 0);

    /* Nothing at all, and missing arguments. */
    r = build(s, NULL, 3, NULL, &geo);
    assert_int_equal(r.triangles, 0);
    assert_int_equal(lava_surface_build(NULL, g, 5, NULL, &geo, &r), -1);
    assert_int_equal(lava_surface_build(s, g, 5, NULL, NULL, &r), -1);
    assert_int_equal(lava_surface_build(s, g, 5, NULL, &geo, NULL), 0);
    lava_surface_destroy(NULL);
    lava_geometry_free(&geo);
    lava_geometry_free(&ref);
    lava_surface_destroy(s);
}

/* ---- Weights ------------------------------------------------------------------------------- */

static void test_group_weight_shrinks_smoothly(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    lava_ball b = ball(0.0, 10.0, 0.0, 2.5, 0.5);
    lava_metaball_group g = {&b, 1, 1};
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = 0.15;
    float w = 0.8f;
    o.group_weights = &w;
    build(s, &g, 1, &o, &geo);
    mesh_info m = inspect(&geo);
    double ri = lava_surface_iso_radius(2.5, 0.5, 0.8);
    assert_true(m.closed);
    assert_true(fabs(m.volume / (4.0 / 3.0 * PI * ri * ri * ri) - 1.0) < 0.02);

    /* Volume grows steadily with the weight: no step anywhere on the way. */
    double prev = 0.0;
    for (int i = 0; i <= 20; i++) {
        w = 0.55f + 0.0225f * (float)i;
        build(s, &g, 1, &o, &geo);
        m = inspect(&geo);
        double rw = lava_surface_iso_radius(2.5, 0.5, w);
        double exact = 4.0 / 3.0 * PI * rw * rw * rw;
        assert_true(m.volume > prev);
        assert_true(fabs(m.volume - exact) < 0.02 * exact + 0.02); /* + a few cells' volume */
        prev = m.volume;
    }
    w = 0.45f; /* the peak no longer reaches the threshold */
    lava_surface_report r = build(s, &g, 1, &o, &geo);
    assert_int_equal(r.triangles, 0);
    w = 0.0f;
    r = build(s, &g, 1, &o, &geo);
    assert_int_equal(r.groups_skipped, 1);
    w = NAN;
    r = build(s, &g, 1, &o, &geo);
    assert_true(r.flags & LAVA_SURFACE_OPTIONS_CLAMPED);
    assert_true(r.triangles > 0); /* treated as 1 */
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- Temperature --------------------------------------------------------------------------- */

static void test_temperature_is_the_field_weighted_mean(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    lava_ball b[2] = {ball(-0.5, 5.0, 0.0, 1.5, 0.0), ball(0.5, 5.0, 0.0, 1.5, 1.0)};
    lava_metaball_group g = {b, 2, 1};
    build(s, &g, 1, NULL, &geo);
    int seen_cold = 0, seen_hot = 0, seen_mixed = 0;
    for (uint32_t v = 0; v < geo.vertex_count; v++) {
        const float *p = geo.vertices[v].position;
        float t = geo.vertices[v].temperature;
        double d0 = hypot(hypot(p[0] + 0.5, p[1] - 5.0), p[2]);
        double d1 = hypot(hypot(p[0] - 0.5, p[1] - 5.0), p[2]);
        if (d1 >= 1.501) {
            assert_true(t == 0.0f); /* only the cold ball reaches here */
            seen_cold = 1;
        } else if (d0 >= 1.501) {
            assert_true(fabs(t - 1.0f) < 1e-6);
            seen_hot = 1;
        } else {
            const double pd[3] = {p[0], p[1], p[2]};
            double tr;
            lava_surface_field(b, 2, 1.0, pd, NULL, &tr);
            assert_true(fabs(t - tr) < 0.01);
            seen_mixed = 1;
        }
    }
    assert_true(seen_cold && seen_hot && seen_mixed);
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

/* ---- View-sized cells and reuse ------------------------------------------------------------ */

static void test_cell_for_view(void **state)
{
    (void)state;
    assert_true(fabs(lava_surface_cell_for_view(40.0, 800.0, 4.0) - 0.2) < 1e-12);
    assert_true(lava_surface_cell_for_view(40.0, 1e6, 1.0) == LAVA_SURFACE_DEFAULT_MIN_CELL);
    assert_true(lava_surface_cell_for_view(40.0, 10.0, 4.0) == LAVA_SURFACE_DEFAULT_MAX_CELL);
    assert_true(lava_surface_cell_for_view(NAN, 800.0, 4.0) == LAVA_SURFACE_DEFAULT_CELL);
    assert_true(lava_surface_cell_for_view(40.0, 0.0, 4.0) == LAVA_SURFACE_DEFAULT_CELL);
    assert_true(lava_surface_cell_for_view(40.0, 800.0, -1.0) == LAVA_SURFACE_DEFAULT_CELL);
    assert_true(lava_surface_cell_for_view(40.0, INFINITY, 4.0) == LAVA_SURFACE_DEFAULT_CELL);
}

static void test_rebuild_is_identical_and_reuses_memory(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0}, first = {0};
    unsigned seed = 99;
    lava_ball b[300];
    lava_metaball_group g[3];
    for (int i = 0; i < 300; i++)
        b[i] = ball(4.0 * (i / 100) + frand(&seed), 5.0 + 2.0 * frand(&seed), frand(&seed),
                    0.8, frand(&seed));
    for (int k = 0; k < 3; k++) {
        g[k].balls = b + 100 * k;
        g[k].ball_count = 100;
        g[k].blob_id = (uint32_t)k;
    }
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = 0.2;
    lava_surface_report r1 = build(s, g, 3, &o, &first);
    for (int rep = 0; rep < 3; rep++) {
        build(s, g, 3, &o, &geo);
        const void *vp = geo.vertices, *ip = geo.indices;
        uint32_t vc = geo.vertex_capacity, ic = geo.index_capacity;
        lava_surface_report r = build(s, g, 3, &o, &geo);
        /* Steady state: the output lists are not reallocated. */
        assert_ptr_equal(vp, geo.vertices);
        assert_ptr_equal(ip, geo.indices);
        assert_int_equal(vc, geo.vertex_capacity);
        assert_int_equal(ic, geo.index_capacity);
        assert_int_equal(r.triangles, r1.triangles);
        assert_int_equal(r.cells_visited, r1.cells_visited);
        assert_memory_equal(first.vertices, geo.vertices, first.vertex_count * sizeof(lava_vertex));
        assert_memory_equal(first.indices, geo.indices, first.index_count * sizeof(uint32_t));
    }
    mesh_info m = inspect(&geo);
    assert_true(m.closed);
    assert_true(m.components >= 3);
    lava_geometry_free(&geo);
    lava_geometry_free(&first);
    lava_surface_destroy(s);
}

static void test_append_keeps_what_is_there(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0}, ref = {0};
    lava_ball b = ball(0.0, 5.0, 0.0, 2.0, 0.5);
    lava_metaball_group g = {&b, 1, 1};
    build(s, &g, 1, NULL, &ref);
    /* A backend's mesh already in the list: a closed tetrahedron. */
    const float p[4][3] = {{10, 0, 0}, {11, 0, 0}, {10, 1, 0}, {10, 0, 1}}, n[3] = {0, 1, 0};
    assert_int_equal(lava_geometry_reserve(&geo, 4, 12), 0);
    for (int i = 0; i < 4; i++)
        lava_geometry_push_vertex(&geo, p[i], n, 0.0f);
    lava_geometry_push_triangle(&geo, 0, 2, 1);
    lava_geometry_push_triangle(&geo, 0, 1, 3);
    lava_geometry_push_triangle(&geo, 0, 3, 2);
    lava_geometry_push_triangle(&geo, 1, 2, 3);
    lava_surface_options o = lava_surface_options_default();
    o.append = 1;
    lava_surface_report r;
    assert_int_equal(lava_surface_build(s, &g, 1, &o, &geo, &r), 0);
    assert_int_equal(r.vertices, ref.vertex_count);
    assert_int_equal(geo.vertex_count, 4 + ref.vertex_count);
    assert_int_equal(geo.index_count, 12 + ref.index_count);
    assert_memory_equal(geo.vertices + 4, ref.vertices, ref.vertex_count * sizeof(lava_vertex));
    for (uint32_t i = 0; i < ref.index_count; i++)
        assert_int_equal(geo.indices[12 + i], ref.indices[i] + 4);
    mesh_info m = inspect(&geo);
    assert_true(m.closed);
    assert_int_equal(m.components, 2);
    lava_geometry_free(&geo);
    lava_geometry_free(&ref);
    lava_surface_destroy(s);
}

/* ---- Merges and splits blended over time ------------------------------------------------- */

typedef struct ray_hit {
    uint32_t ray, comp;
    double x;
} ray_hit;

static int cmp_hit(const void *a, const void *b)
{
    const ray_hit *p = a, *q = b;
    if (p->ray != q->ray)
        return p->ray < q->ray ? -1 : 1;
    if (p->comp != q->comp)
        return p->comp < q->comp ? -1 : 1;
    return (p->x > q->x) - (p->x < q->x);
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Volume inside any of the mesh's closed pieces (overlapping pieces count once): rays along x
   on a grid of step d over [y0, y1] x [z0, z1], each piece's crossings paired into intervals,
   the intervals of all pieces merged. What the eye sees of the wax, not the sum of pieces. */
static double union_volume(const lava_geometry *g, double y0, double y1, double z0, double z1,
                           double d)
{
    uint32_t ny = (uint32_t)((y1 - y0) / d) + 1, nz = (uint32_t)((z1 - z0) / d) + 1;
    uint32_t *label = label_vertices(g);
    size_t cap = 1024, n = 0;
    ray_hit *hit = malloc(cap * sizeof *hit);
    assert_non_null(hit);
    for (uint32_t t = 0; t < g->index_count / 3; t++) {
        const float *p[3];
        for (int k = 0; k < 3; k++)
            p[k] = g->vertices[g->indices[3 * t + k]].position;
        double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
        for (int k = 0; k < 3; k++)
            for (int a = 0; a < 2; a++) {
                lo[a] = fmin(lo[a], p[k][1 + a]);
                hi[a] = fmax(hi[a], p[k][1 + a]);
            }
        /* Ray (j, k) runs at y0 + (j + 0.37) d, z0 + (k + 0.61) d: off the lattice. */
        int ja = (int)ceil((lo[0] - y0) / d - 0.37), jb = (int)floor((hi[0] - y0) / d - 0.37);
        int ka = (int)ceil((lo[1] - z0) / d - 0.61), kb = (int)floor((hi[1] - z0) / d - 0.61);
        for (int j = ja < 0 ? 0 : ja; j <= jb && j < (int)ny; j++)
            for (int k = ka < 0 ? 0 : ka; k <= kb && k < (int)nz; k++) {
                double y = y0 + (j + 0.37) * d, z = z0 + (k + 0.61) * d;
                double ax = p[1][1] - p[0][1], ay = p[1][2] - p[0][2];
                double bx = p[2][1] - p[0][1], by = p[2][2] - p[0][2];
                double det = ax * by - ay * bx;
                if (fabs(det) < 1e-14)
                    continue;
                double u = ((y - p[0][1]) * by - (z - p[0][2]) * bx) / det;
                double v = (ax * (z - p[0][2]) - ay * (y - p[0][1])) / det;
                if (u < 0.0 || v < 0.0 || u + v > 1.0)
                    continue;
                if (n == cap) {
                    cap *= 2;
                    hit = realloc(hit, cap * sizeof *hit);
                    assert_non_null(hit);
                }
                hit[n].ray = (uint32_t)j * nz + (uint32_t)k;
                hit[n].comp = label[g->indices[3 * t]];
                hit[n].x = p[0][0] + u * (p[1][0] - p[0][0]) + v * (p[2][0] - p[0][0]);
                n++;
            }
    }
    qsort(hit, n, sizeof *hit, cmp_hit);
    double volume = 0.0;
    for (size_t a = 0; a < n;) {
        size_t b = a, m = 0;
        while (b < n && hit[b].ray == hit[a].ray)
            b++;
        /* Intervals of each piece, as +1 / -1 events, then the length covered by any. */
        double ev[256][2];
        for (size_t c = a; c < b;) {
            size_t e = c;
            while (e < b && hit[e].comp == hit[c].comp)
                e++;
            if ((e - c) % 2 == 0) /* a ray grazing an edge can see an odd count: skip it */
                for (size_t q = c; q + 1 < e && m + 2 <= 256; q += 2) {
                    ev[m][0] = hit[q].x;
                    ev[m++][1] = 1.0;
                    ev[m][0] = hit[q + 1].x;
                    ev[m++][1] = -1.0;
                }
            c = e;
        }
        qsort(ev, m, sizeof ev[0], cmp_double);
        double depth = 0.0, start = 0.0;
        for (size_t q = 0; q < m; q++) {
            if (depth == 0.0 && ev[q][1] > 0.0)
                start = ev[q][0];
            depth += ev[q][1];
            if (depth == 0.0)
                volume += (ev[q][0] - start) * d * d;
        }
        a = b;
    }
    free(hit);
    free(label);
    return volume;
}

/* A flat pool of balls, and a small blob resting on it: its surface just touching the
   pool's (two surfaces pressed together), or merged with it (one surface with a neck). */
typedef struct pool_scene {
    lava_ball pool[162], blob[5], both[167];
} pool_scene;

static void pool_scene_make(pool_scene *p)
{
    const double R = 1.1, T = LAVA_SURFACE_DEFAULT_THRESHOLD;
    int n = 0;
    for (int i = 0; i < 9; i++)
        for (int k = 0; k < 9; k++)
            for (int j = 0; j < 2; j++)
                p->pool[n++] = ball(-2.0 + 0.5 * i, 3.0 + 0.5 * j, -2.0 + 0.5 * k, R, 0.3);
    /* The pool's top and the blob's bottom on the axis, by bisection. */
    double lo = 3.5, hi = 6.0;
    for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi), q[3] = {0.01, mid, 0.01};
        if (lava_surface_field(p->pool, 162, 1.0, q, NULL, NULL) > T)
            lo = mid;
        else
            hi = mid;
    }
    double top = lo;
    const double off[5][2] = {{0, 0}, {0.5, 0}, {-0.5, 0}, {0, 0.5}, {0, -0.5}};
    for (int b = 0; b < 5; b++)
        p->blob[b] = ball(off[b][0], 0.0, off[b][1], R, 0.9);
    lo = -2.0;
    hi = 0.0;
    for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi), q[3] = {0.01, mid, 0.01};
        if (lava_surface_field(p->blob, 5, 1.0, q, NULL, NULL) > T)
            hi = mid;
        else
            lo = mid;
    }
    for (int b = 0; b < 5; b++)
        p->blob[b].y = (float)(top - hi);
    memcpy(p->both, p->pool, sizeof p->pool);
    memcpy(p->both + 162, p->blob, sizeof p->blob);
}

/* Union volume of each frame of a merge (merging = 1: two groups, then one) or a split (the
   other way) at 30 frames per second, with blending over blend_time (0 = none). */
static void run_event(const pool_scene *p, int merging, double blend_time, double *vol,
                      int frames, int event_frame)
{
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0};
    lava_surface_options o = lava_surface_options_default();
    o.blend_time = blend_time;
    lava_metaball_group two[2] = {{p->pool, 162, 1}, {p->blob, 5, 2}};
    lava_metaball_group one = {p->both, 167, 1};
    for (int f = 0; f < frames; f++) {
        o.time = f / 30.0;
        int apart = merging ? f < event_frame : f >= event_frame;
        build(s, apart ? two : &one, apart ? 2 : 1, &o, &geo);
        vol[f] = union_volume(&geo, 1.0, 8.0, -4.0, 4.0, 0.04);
    }
    lava_geometry_free(&geo);
    lava_surface_destroy(s);
}

static void test_merges_and_splits_do_not_jump(void **state)
{
    (void)state;
    pool_scene *p = malloc(sizeof *p);
    assert_non_null(p);
    pool_scene_make(p);
    enum { FRAMES = 24, EVENT = 4 };
    double hard[FRAMES], soft[FRAMES];
    for (int merging = 0; merging < 2; merging++) {
        run_event(p, merging, 0.0, hard, FRAMES, EVENT);
        run_event(p, merging, 0.4, soft, FRAMES, EVENT);
        /* Unblended, the neck appears (or vanishes) in one frame: that is the jump. */
        double jump = fabs(hard[EVENT] - hard[EVENT - 1]);
        if (!(jump > 0.02))
            fail_msg("%s: the scene shows no jump to smooth (%g cm^3)", merging ? "merge" : "split",
                     jump);
        double worst = 0.0;
        for (int f = 1; f < FRAMES; f++)
            worst = fmax(worst, fabs(soft[f] - soft[f - 1]));
        /* Blended over 12 frames, no frame changes by more than a fifth of it... */
        if (!(worst < 0.2 * jump))
            fail_msg("%s: blended frames change by up to %g cm^3, the jump is %g", merging ?
                     "merge" : "split", worst, jump);
        /* ... it starts where the last frame was and ends where the event leads. */
        assert_true(fabs(soft[EVENT - 1] - hard[EVENT - 1]) < 1e-9);
        assert_true(fabs(soft[FRAMES - 1] - hard[FRAMES - 1]) < 1e-9);
    }
    free(p);
}

/* Groups that split, merge and trade balls every frame, ids that come and go, time that
   jumps back: every frame still a set of closed surfaces, and bad blend options are no
   blending at all. */
static void test_blending_survives_churn(void **state)
{
    (void)state;
    lava_surface *s = lava_surface_create();
    lava_geometry geo = {0}, plain = {0};
    lava_surface_options o = lava_surface_options_default();
    o.blend_time = 0.3;
    unsigned seed = 7;
    lava_ball b[240];
    for (int i = 0; i < 240; i++)
        b[i] = ball(6.0 * frand(&seed) - 3.0, 2.0 + 4.0 * frand(&seed), 6.0 * frand(&seed) - 3.0,
                    0.9, frand(&seed));
    lava_ball sorted[240];
    lava_metaball_group g[12];
    int blended = 0;
    for (int f = 0; f < 40; f++) {
        o.time = f == 25 ? 0.0 : f / 30.0; /* frame 25 goes back in time */
        for (int i = 0; i < 240; i++)
            b[i].y += (float)(0.05 * (frand(&seed) - 0.5));
        /* 1..12 groups of consecutive balls, ids drawn from 1..8 (repeats skipped). */
        uint32_t count = 1 + (uint32_t)(frand(&seed) * 12.0), used = 0, at = 0;
        memcpy(sorted, b, sizeof b);
        for (uint32_t k = 0; k < count && at < 240; k++) {
            uint32_t n = k + 1 == count ? 240 - at : (uint32_t)(frand(&seed) * 40.0);
            uint32_t id = 1 + (uint32_t)(frand(&seed) * 8.0);
            int dup = 0;
            for (uint32_t q = 0; q < used; q++)
                dup |= g[q].blob_id == id;
            if (dup)
                continue;
            g[used++] = (lava_metaball_group){sorted + at, n, id};
            at += n;
        }
        lava_surface_report r = build(s, g, used, &o, &geo);
        assert_int_equal(r.flags & LAVA_SURFACE_OUT_OF_MEMORY, 0);
        blended += r.groups_surfaced + r.groups_skipped > used; /* bridges drawn too */
        mesh_info m = inspect(&geo);
        assert_true(m.closed);
    }
    assert_true(blended > 5);
    /* Blending off, or a time that is not a number: the groups exactly as given. */
    lava_metaball_group one = {b, 240, 1};
    lava_surface_options p = lava_surface_options_default();
    build(s, &one, 1, &p, &plain);
    o.time = NAN;
    build(s, &one, 1, &o, &geo);
    assert_int_equal(geo.index_count, plain.index_count);
    assert_memory_equal(geo.vertices, plain.vertices, plain.vertex_count * sizeof(lava_vertex));
    o.time = 100.0;
    o.blend_time = INFINITY;
    build(s, &one, 1, &o, &geo);
    assert_memory_equal(geo.vertices, plain.vertices, plain.vertex_count * sizeof(lava_vertex));
    lava_geometry_free(&geo);
    lava_geometry_free(&plain);
    lava_surface_destroy(s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_gradient_matches_finite_differences),
        cmocka_unit_test(test_iso_radius_is_where_the_field_meets_the_threshold),
        cmocka_unit_test(test_single_ball_volume_closed_and_outward),
        cmocka_unit_test(test_cluster_closed_wound_outward_on_the_field),
        cmocka_unit_test(test_saddles_stay_closed),
        cmocka_unit_test(test_touching_blobs_stay_two_surfaces),
        cmocka_unit_test(test_cost_grows_with_area_not_volume),
        cmocka_unit_test(test_y_range),
        cmocka_unit_test(test_cell_size_clamped_and_reported),
        cmocka_unit_test(test_caps_bound_the_work),
        cmocka_unit_test(test_bad_balls_and_groups_are_skipped),
        cmocka_unit_test(test_group_weight_shrinks_smoothly),
        cmocka_unit_test(test_temperature_is_the_field_weighted_mean),
        cmocka_unit_test(test_cell_for_view),
        cmocka_unit_test(test_rebuild_is_identical_and_reuses_memory),
        cmocka_unit_test(test_append_keeps_what_is_there),
        cmocka_unit_test(test_merges_and_splits_do_not_jump),
        cmocka_unit_test(test_blending_survives_churn),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
