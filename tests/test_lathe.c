/* Tests for the lamp lathe: closed, outward-wound surfaces whose enclosed volumes match the
   profiles, normals that agree with the winding, tessellation that follows height, bad input. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "coil.h"
#include "lathe.h"

#define PI 3.14159265358979323846

/* A lamp built in code: curved bottle, two-part base with a step, cone-and-disc cap. */
static void make_theme(lava_theme *t, double bottle_height)
{
    memset(t, 0, sizeof *t);
    t->bottle.height = bottle_height;
    t->bottle.degree = 2;
    t->bottle.coeff[0] = 5.0;    /* r(t) = 5 + 3t - 4t^2: bulges, then tapers */
    t->bottle.coeff[1] = 3.0;
    t->bottle.coeff[2] = -4.0;
    t->glass_thickness = 0.4;
    t->base_count = 2;
    t->base[0] = (lava_section){ .shape = LAVA_SECTION_CONE, .height = 9.0, .bottom = 8.0,
                                 .top = 5.0 };
    t->base[1] = (lava_section){ .shape = LAVA_SECTION_CYLINDER, .height = 2.0, .bottom = 6.0,
                                 .top = 6.0 };
    t->cap_count = 2;
    t->cap[0] = (lava_section){ .shape = LAVA_SECTION_CONE, .height = 5.0, .bottom = 4.0,
                                .top = 2.0 };
    t->cap[1] = (lava_section){ .shape = LAVA_SECTION_DISC, .height = 0.5, .bottom = 2.5,
                                .top = 2.5 };
}

/* Enclosed volume by the divergence theorem: positive only if the winding faces outward. */
static double signed_volume(const lava_geometry *g)
{
    double v = 0.0;
    for (uint32_t i = 0; i + 2 < g->index_count; i += 3) {
        const float *a = g->vertices[g->indices[i]].position;
        const float *b = g->vertices[g->indices[i + 1]].position;
        const float *c = g->vertices[g->indices[i + 2]].position;
        v += a[0] * ((double)b[1] * c[2] - (double)b[2] * c[1])
           - a[1] * ((double)b[0] * c[2] - (double)b[2] * c[0])
           + a[2] * ((double)b[0] * c[1] - (double)b[1] * c[0]);
    }
    return v / 6.0;
}

/* pi * integral of r^2 over the profile, by Simpson's rule. */
static double bottle_volume(const lava_bottle *b, double thickness)
{
    const int n = 2000;
    double s = 0.0;
    for (int i = 0; i <= n; i++) {
        double r = lava_bottle_radius(b, b->height * i / n) + thickness;
        double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
        s += w * r * r;
    }
    return PI * s * (b->height / n) / 3.0;
}

static double sections_volume(const lava_section *s, int count)
{
    double v = 0.0;
    for (int k = 0; k < count; k++) {
        const int n = 200;
        double acc = 0.0;
        for (int i = 0; i <= n; i++) {
            double r = lava_section_radius(&s[k], (double)i / n);
            double w = (i == 0 || i == n) ? 1.0 : (i % 2 ? 4.0 : 2.0);
            acc += w * r * r;
        }
        v += PI * acc * (s[k].height / n) / 3.0;
    }
    return v;
}

/* A regular n-gon covers this fraction of its circle's area. */
static double polygon_factor(int n)
{
    return n / (2.0 * PI) * sin(2.0 * PI / n);
}

static void check_wellformed(const lava_geometry *g)
{
    assert_true(g->vertex_count > 0);
    assert_int_equal(g->index_count % 3, 0);
    for (uint32_t i = 0; i < g->index_count; i++)
        assert_true(g->indices[i] < g->vertex_count);
    for (uint32_t i = 0; i < g->vertex_count; i++) {
        const lava_vertex *v = &g->vertices[i];
        double len = 0.0;
        for (int k = 0; k < 3; k++) {
            assert_true(isfinite(v->position[k]));
            len += (double)v->normal[k] * v->normal[k];
        }
        assert_true(fabs(sqrt(len) - 1.0) < 1e-4);
    }
}

/* Every triangle's winding must agree with the normals its vertices carry. */
static void check_winding_matches_normals(const lava_geometry *g)
{
    int degenerate = 0;
    for (uint32_t i = 0; i < g->index_count; i += 3) {
        const lava_vertex *a = &g->vertices[g->indices[i]];
        const lava_vertex *b = &g->vertices[g->indices[i + 1]];
        const lava_vertex *c = &g->vertices[g->indices[i + 2]];
        double u[3], w[3], n[3], avg[3];
        for (int k = 0; k < 3; k++) {
            u[k] = (double)b->position[k] - a->position[k];
            w[k] = (double)c->position[k] - a->position[k];
            avg[k] = (double)a->normal[k] + b->normal[k] + c->normal[k];
        }
        n[0] = u[1] * w[2] - u[2] * w[1];
        n[1] = u[2] * w[0] - u[0] * w[2];
        n[2] = u[0] * w[1] - u[1] * w[0];
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (len < 1e-9) {
            degenerate++;
            continue;
        }
        double d = (n[0] * avg[0] + n[1] * avg[1] + n[2] * avg[2]) / len;
        assert_true(d > 0.5);
    }
    assert_true(degenerate < 8);
}

/* Side vertices' normals point away from the axis (or are flat, on discs). */
static void check_normals_outward(const lava_geometry *g)
{
    for (uint32_t i = 0; i < g->vertex_count; i++) {
        const lava_vertex *v = &g->vertices[i];
        double radial = (double)v->normal[0] * v->position[0] +
                        (double)v->normal[2] * v->position[2];
        assert_true(radial > -1e-4);
    }
}

static void test_parts_are_closed_and_outward(void **state)
{
    (void)state;
    lava_theme t;
    make_theme(&t, 30.0);
    lava_lamp_geometry g;
    memset(&g, 0, sizeof g);
    assert_int_equal(lava_lathe_build_lamp(&t, &g), 0);
    const lava_geometry *parts[4] = { &g.base, &g.cap, &g.glass, &g.liquid };
    for (int p = 0; p < 4; p++) {
        check_wellformed(parts[p]);
        check_winding_matches_normals(parts[p]);
        check_normals_outward(parts[p]);
    }
    double f = polygon_factor(LAVA_LATHE_DEFAULT_SEGMENTS);
    double liquid = bottle_volume(&t.bottle, 0.0) * f;
    double glass = bottle_volume(&t.bottle, t.glass_thickness) * f;
    double base = sections_volume(t.base, t.base_count) * f;
    double cap = sections_volume(t.cap, t.cap_count) * f;
    assert_true(fabs(signed_volume(&g.liquid) - liquid) < 0.005 * liquid);
    assert_true(fabs(signed_volume(&g.glass) - glass) < 0.005 * glass);
    assert_true(fabs(signed_volume(&g.base) - base) < 0.005 * base);
    assert_true(fabs(signed_volume(&g.cap) - cap) < 0.005 * cap);
    assert_int_equal(g.coil.index_count, 0);   /* none asked for */
    lava_lathe_free(&g);
    assert_null(g.base.vertices);
}

/* The coil: a closed tube wound outward whose volume is the wire's section along the helix,
   resting on the glass's bottom, inside the glass. */
static void test_coil(void **state)
{
    (void)state;
    lava_theme t;
    make_theme(&t, 30.0);
    t.coil = (lava_coil){ .turns = 3.5, .radius = 2.5, .height = 1.5, .wire = 0.15 };
    lava_lamp_geometry g;
    memset(&g, 0, sizeof g);
    assert_int_equal(lava_lathe_build_lamp(&t, &g), 0);
    check_wellformed(&g.coil);
    check_winding_matches_normals(&g.coil);
    double sweep = 2.0 * 3.14159265358979 * t.coil.turns;
    double rise = t.coil.height - t.coil.wire;
    double length = sqrt(sweep * t.coil.radius * sweep * t.coil.radius + rise * rise);
    double want = length * t.coil.wire * t.coil.wire * 0.5 * LAVA_COIL_SIDES *
                  sin(2.0 * 3.14159265358979 / LAVA_COIL_SIDES);
    double got = signed_volume(&g.coil);
    assert_true(fabs(got - want) < 0.01 * want);
    float lo = 1e9f, hi = -1e9f, far = 0.0f;
    for (uint32_t i = 0; i < g.coil.vertex_count; i++) {
        const float *p = g.coil.vertices[i].position;
        lo = fminf(lo, p[1]);
        hi = fmaxf(hi, p[1]);
        far = fmaxf(far, sqrtf(p[0] * p[0] + p[2] * p[2]));
    }
    assert_true(fabsf(lo) < 0.01f);
    assert_true(fabsf(hi - (float)(t.coil.height + t.coil.wire)) < 0.01f);
    assert_true(far <= (float)(t.coil.radius + t.coil.wire) + 1e-4f);
    assert_true(far < (float)lava_bottle_radius(&t.bottle, 0.0));
    lava_lathe_free(&g);
}

static void test_parts_sit_where_the_theme_says(void **state)
{
    (void)state;
    lava_theme t;
    make_theme(&t, 30.0);
    lava_lamp_geometry g;
    memset(&g, 0, sizeof g);
    assert_int_equal(lava_lathe_build_lamp(&t, &g), 0);
    double lo, hi, rmax;
    lava_lathe_bounds(&t, &lo, &hi, &rmax);
    assert_true(fabs(lo - -11.0) < 1e-9);
    assert_true(fabs(hi - 35.5) < 1e-9);
    assert_true(fabs(rmax - 8.0) < 1e-6); /* the base's foot is the widest part */

    struct { const lava_geometry *g; double y0, y1; } spans[4] = {
        { &g.base, -11.0, 0.0 }, { &g.cap, 30.0, 35.5 },
        { &g.glass, 0.0, 30.0 }, { &g.liquid, 0.0, 30.0 } };
    for (int p = 0; p < 4; p++) {
        float ymin = 1e9f, ymax = -1e9f;
        for (uint32_t i = 0; i < spans[p].g->vertex_count; i++) {
            const float *q = spans[p].g->vertices[i].position;
            ymin = fminf(ymin, q[1]);
            ymax = fmaxf(ymax, q[1]);
            double r = sqrt((double)q[0] * q[0] + (double)q[2] * q[2]);
            /* No vertex sticks out of the outline the silhouette function reports. */
            assert_true(r <= lava_lathe_silhouette_radius(&t, q[1]) + 1e-3);
        }
        assert_true(fabs(ymin - spans[p].y0) < 1e-4);
        assert_true(fabs(ymax - spans[p].y1) < 1e-4);
    }
    /* The glass's outer surface is the inner radius plus the thickness. */
    for (uint32_t i = 0; i < g.glass.vertex_count; i++) {
        const lava_vertex *v = &g.glass.vertices[i];
        if (fabs(v->normal[1]) > 0.999)
            continue; /* end discs */
        double r = sqrt((double)v->position[0] * v->position[0] +
                        (double)v->position[2] * v->position[2]);
        assert_true(fabs(r - (lava_bottle_radius(&t.bottle, v->position[1]) + 0.4)) < 1e-4);
    }
    /* The base's top disc glows (temperature 1), nothing else does. */
    int glowing = 0;
    for (uint32_t i = 0; i < g.base.vertex_count; i++) {
        const lava_vertex *v = &g.base.vertices[i];
        if (v->temperature > 0.5f) {
            glowing++;
            assert_true(fabsf(v->position[1]) < 1e-5f);
            assert_true(v->normal[1] > 0.999f);
        }
    }
    assert_true(glowing > LAVA_LATHE_DEFAULT_SEGMENTS);
    for (uint32_t i = 0; i < g.cap.vertex_count; i++)
        assert_true(g.cap.vertices[i].temperature == 0.0f);
    lava_lathe_free(&g);
}

static void test_silhouette(void **state)
{
    (void)state;
    lava_theme t;
    make_theme(&t, 30.0);
    assert_true(fabs(lava_lathe_silhouette_radius(&t, -11.0) - 8.0) < 1e-9);
    assert_true(fabs(lava_lathe_silhouette_radius(&t, -6.5) - 6.5) < 1e-9);
    /* At a junction the wider neighbour wins: base top (6) against glass bottom (5.4). */
    assert_true(fabs(lava_lathe_silhouette_radius(&t, 0.0) - 6.0) < 1e-9);
    double mid = lava_bottle_radius(&t.bottle, 15.0) + 0.4;
    assert_true(fabs(lava_lathe_silhouette_radius(&t, 15.0) - mid) < 1e-9);
    assert_true(fabs(lava_lathe_silhouette_radius(&t, 32.5) - 3.0) < 1e-9);
    assert_true(lava_lathe_silhouette_radius(&t, -11.5) == 0.0);
    assert_true(lava_lathe_silhouette_radius(&t, 36.0) == 0.0);
    assert_true(lava_lathe_silhouette_radius(&t, NAN) == 0.0);
    assert_true(lava_lathe_silhouette_radius(NULL, 1.0) == 0.0);
}

static void test_rings_follow_height(void **state)
{
    (void)state;
    lava_theme a, b;
    make_theme(&a, 20.0);
    make_theme(&b, 40.0);
    lava_lamp_geometry ga, gb;
    memset(&ga, 0, sizeof ga);
    memset(&gb, 0, sizeof gb);
    assert_int_equal(lava_lathe_build_lamp(&a, &ga), 0);
    assert_int_equal(lava_lathe_build_lamp(&b, &gb), 0);
    int n = LAVA_LATHE_DEFAULT_SEGMENTS;
    /* Profile rings plus two end discs of n + 1 vertices. */
    uint32_t rings_a = (ga.liquid.vertex_count - 2 * (n + 1)) / n;
    uint32_t rings_b = (gb.liquid.vertex_count - 2 * (n + 1)) / n;
    assert_int_equal(rings_a, lava_lathe_rings(20.0, LAVA_LATHE_DEFAULT_STEP));
    assert_int_equal(rings_b, lava_lathe_rings(40.0, LAVA_LATHE_DEFAULT_STEP));
    assert_true(rings_b >= 2 * rings_a - 2);

    /* More segments, more vertices; the same step keeps the rings. */
    lava_lathe_options o = { 128, LAVA_LATHE_DEFAULT_STEP };
    assert_int_equal(lava_lathe_build_lamp_ex(&a, &o, &gb), 0);
    assert_int_equal(gb.liquid.vertex_count, rings_a * 128 + 2 * 129);
    /* Rebuilding into used geometry replaces it rather than appending. */
    assert_int_equal(lava_lathe_build_lamp(&a, &gb), 0);
    assert_int_equal(gb.liquid.vertex_count, ga.liquid.vertex_count);
    assert_int_equal(gb.base.index_count, ga.base.index_count);
    lava_lathe_free(&ga);
    lava_lathe_free(&gb);
}

static void test_curved_section(void **state)
{
    (void)state;
    lava_theme t;
    make_theme(&t, 30.0);
    t.base_count = 1;
    t.base[0] = (lava_section){ .shape = LAVA_SECTION_CURVE, .height = 10.0, .degree = 2,
                                .coeff = { 7.0, -2.0, 1.0 } };
    lava_lamp_geometry g;
    memset(&g, 0, sizeof g);
    assert_int_equal(lava_lathe_build_lamp(&t, &g), 0);
    check_wellformed(&g.base);
    check_winding_matches_normals(&g.base);
    double want = sections_volume(t.base, 1) * polygon_factor(LAVA_LATHE_DEFAULT_SEGMENTS);
    assert_true(fabs(signed_volume(&g.base) - want) < 0.005 * want);
    /* A sculpted section gets rings by height, not just two. */
    int n = LAVA_LATHE_DEFAULT_SEGMENTS;
    assert_true(g.base.vertex_count >= (uint32_t)(lava_lathe_rings(10.0, 0.5) * n));
    lava_lathe_free(&g);
}

static void test_bad_input_never_crashes(void **state)
{
    (void)state;
    lava_lamp_geometry g;
    memset(&g, 0, sizeof g);
    assert_int_equal(lava_lathe_build_lamp(NULL, &g), -1);
    assert_int_equal(lava_lathe_build_lamp(NULL, NULL), -1);

    lava_theme t;
    make_theme(&t, 30.0);
    t.bottle.degree = 99;
    t.bottle.coeff[0] = -3.0;       /* negative radius: clamped to the axis */
    t.glass_thickness = NAN;
    t.base_count = 40;              /* more than the array holds */
    t.base[0].height = NAN;
    t.base[1].height = -2.0;
    t.cap_count = -5;
    lava_lathe_options o = { 3, -1.0 };
    assert_int_equal(lava_lathe_build_lamp_ex(&t, &o, &g), 0);
    const lava_geometry *parts[4] = { &g.base, &g.cap, &g.glass, &g.liquid };
    for (int p = 0; p < 4; p++)
        for (uint32_t i = 0; i < parts[p]->vertex_count; i++)
            for (int k = 0; k < 3; k++) {
                assert_true(isfinite(parts[p]->vertices[i].position[k]));
                assert_true(isfinite(parts[p]->vertices[i].normal[k]));
            }
    assert_int_equal(g.cap.vertex_count, 0);

    /* No bottle at all: nothing to lathe, still no crash. */
    t.bottle.height = 0.0;
    assert_int_equal(lava_lathe_build_lamp(&t, &g), 0);
    assert_int_equal(g.glass.vertex_count, 0);
    assert_int_equal(g.liquid.vertex_count, 0);
    double lo, hi, r;
    lava_lathe_bounds(&t, &lo, &hi, &r);
    assert_true(isfinite(lo) && isfinite(hi) && isfinite(r));
    lava_lathe_free(&g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_parts_are_closed_and_outward),
        cmocka_unit_test(test_coil),
        cmocka_unit_test(test_parts_sit_where_the_theme_says),
        cmocka_unit_test(test_silhouette),
        cmocka_unit_test(test_rings_follow_height),
        cmocka_unit_test(test_curved_section),
        cmocka_unit_test(test_bad_input_never_crashes),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
