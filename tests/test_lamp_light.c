/* The bulb's light past the wax (src/lamp_light.c): a ball of wax shades what lies beyond it
   from the bulb and nothing beside or below it, the grid measures the wax's volume, and the
   lamp gives off less light with its wax over the bulb than with the wax up. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "geometry.h"
#include "lamp_light.h"

#define PI 3.14159265358979323846
#define HEIGHT 30.0
#define RADIUS 5.0
#define DEPTH 1.5   /* cm of wax over which the light falls to 1/e */

static const float bulb[3] = { 0.0f, -2.0f, 0.0f };

static lava_bottle cylinder(void)
{
    lava_bottle b = { .height = HEIGHT, .degree = 0, .coeff = { RADIUS },
                      .min_radius = RADIUS, .max_radius = RADIUS };
    return b;
}

/* A ball of radius r at c, each triangle wound counter-clockwise seen from outside. */
static void add_ball(lava_geometry *g, const double c[3], double r)
{
    enum { RINGS = 24, SEGMENTS = 48 };
    uint32_t first = g->vertex_count;
    assert_int_equal(lava_geometry_reserve(g, (RINGS + 1) * SEGMENTS, RINGS * SEGMENTS * 6), 0);
    for (int i = 0; i <= RINGS; i++)
        for (int k = 0; k < SEGMENTS; k++) {
            double th = PI * i / RINGS, ph = 2.0 * PI * k / SEGMENTS;
            float n[3] = { (float)(sin(th) * cos(ph)), (float)cos(th), (float)(sin(th) * sin(ph)) };
            float p[3] = { (float)(c[0] + r * n[0]), (float)(c[1] + r * n[1]),
                           (float)(c[2] + r * n[2]) };
            lava_geometry_push_vertex(g, p, n, 1.0f);
        }
    for (int i = 0; i < RINGS; i++)
        for (int k = 0; k < SEGMENTS; k++) {
            uint32_t a = first + (uint32_t)(i * SEGMENTS + k);
            uint32_t b = first + (uint32_t)(i * SEGMENTS + (k + 1) % SEGMENTS);
            uint32_t d = a + SEGMENTS, e = b + SEGMENTS;
            uint32_t tri[2][3] = { { a, d, b }, { b, d, e } };
            for (int t = 0; t < 2; t++) {
                const float *p0 = g->vertices[tri[t][0]].position,
                            *p1 = g->vertices[tri[t][1]].position,
                            *p2 = g->vertices[tri[t][2]].position;
                double u[3], v[3], m[3];
                for (int q = 0; q < 3; q++) {
                    u[q] = p1[q] - p0[q];
                    v[q] = p2[q] - p0[q];
                    m[q] = (p0[q] + p1[q] + p2[q]) / 3.0 - c[q];
                }
                double nx = u[1] * v[2] - u[2] * v[1], ny = u[2] * v[0] - u[0] * v[2],
                       nz = u[0] * v[1] - u[1] * v[0];
                if (nx * nx + ny * ny + nz * nz < 1e-20)
                    continue;   /* the poles' slivers */
                if (nx * m[0] + ny * m[1] + nz * m[2] > 0.0)
                    lava_geometry_push_triangle(g, tri[t][0], tri[t][1], tri[t][2]);
                else
                    lava_geometry_push_triangle(g, tri[t][0], tri[t][2], tri[t][1]);
            }
        }
}

static float at(const lava_lamp_light *l, double x, double y, double z)
{
    const float p[3] = { (float)x, (float)y, (float)z };
    return lava_lamp_light_at(l, p);
}

static void test_bare_bulb(void **state)
{
    (void)state;
    lava_lamp_light l = {0};
    lava_bottle b = cylinder();
    lava_geometry none = {0};
    assert_int_equal(lava_lamp_light_build(&l, &none, &b, bulb, DEPTH), 0);
    assert_true(fabsf(l.output - 1.0f) < 1e-6f);
    assert_true(l.wax_share == 0.0f);
    assert_true(at(&l, 0.0, 15.0, 0.0) == 1.0f);
    unsigned serial = l.serial;
    assert_int_equal(lava_lamp_light_build(&l, NULL, &b, bulb, DEPTH), 0);
    assert_true(l.serial != serial);
    lava_lamp_light_free(&l);
}

/* A ball of wax up the axis: the light is its own below and beside it, and past it falls as
   far as the ball is thick (2 r of wax on the axis). */
static void test_ball_shades_beyond(void **state)
{
    (void)state;
    lava_lamp_light l = {0};
    lava_bottle b = cylinder();
    lava_geometry g = {0};
    const double c[3] = { 0.0, 10.0, 0.0 }, r = 2.0;
    add_ball(&g, c, r);
    assert_int_equal(lava_lamp_light_build(&l, &g, &b, bulb, DEPTH), 0);
    /* the wax's volume, as the grid measured it */
    double share = 4.0 / 3.0 * PI * r * r * r / (PI * RADIUS * RADIUS * HEIGHT);
    if (!(fabs(l.wax_share / share - 1.0) < 0.1))
        fail_msg("wax share %.4f, the ball's %.4f", l.wax_share, share);
    float below = at(&l, 0.0, 4.0, 0.0), beside = at(&l, 4.2, 10.0, 0.0),
          beyond = at(&l, 0.0, 20.0, 0.0), inside = at(&l, 0.0, 10.0, 0.0);
    float expected = expf((float)(-2.0 * r / DEPTH));
    if (!(below > 0.99f && beside > 0.95f))
        fail_msg("unshaded light below %.3f and beside %.3f the ball", below, beside);
    if (!(fabsf(beyond - expected) < 0.03f))
        fail_msg("past the ball %.3f, through 2r of wax %.3f", beyond, expected);
    if (!(inside < below && inside > beyond))
        fail_msg("inside the ball %.3f, not between below %.3f and beyond %.3f", inside, below,
                 beyond);
    /* its shadow widens away from the bulb: a point off the axis past the ball, on the line
       from the bulb through the ball's edge region, is shaded too */
    float off = at(&l, 2.4, 20.0, 0.0);
    if (!(off < 0.6f))
        fail_msg("past the ball on the line from the bulb (x 2.4, y 20): %.3f", off);
    lava_geometry_free(&g);
    lava_lamp_light_free(&l);
}

/* The same wax as a pool over the bulb and as a blob up the bottle: the lamp gives off more
   light with the wax up, and the grid measures the same wax either way. */
static void test_wax_over_bulb_darkens(void **state)
{
    (void)state;
    lava_bottle b = cylinder();
    lava_lamp_light pool = {0}, up = {0};
    lava_geometry low = {0}, high = {0};
    const double r = 3.5, c_low[3] = { 0.0, 3.6, 0.0 }, c_high[3] = { 0.0, 24.0, 0.0 };
    add_ball(&low, c_low, r);
    add_ball(&high, c_high, r);
    assert_int_equal(lava_lamp_light_build(&pool, &low, &b, bulb, DEPTH), 0);
    assert_int_equal(lava_lamp_light_build(&up, &high, &b, bulb, DEPTH), 0);
    print_message("lamp output: wax over the bulb %.3f, wax up %.3f\n", pool.output, up.output);
    if (!(up.output > pool.output + 0.25f && up.output < 1.0f))
        fail_msg("the lamp's output with the wax over the bulb %.3f, with it up %.3f",
                 pool.output, up.output);
    if (!(fabsf(up.wax_share - pool.wax_share) < 0.1f * pool.wax_share))
        fail_msg("the same wax measured as %.4f and %.4f", pool.wax_share, up.wax_share);
    lava_geometry_free(&low);
    lava_geometry_free(&high);
    lava_lamp_light_free(&pool);
    lava_lamp_light_free(&up);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_bare_bulb),
        cmocka_unit_test(test_ball_shades_beyond),
        cmocka_unit_test(test_wax_over_bulb_darkens),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
