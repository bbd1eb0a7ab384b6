/* The coil: a helix about the axis from the glass's bottom up, a ring of LAVA_COIL_SIDES
   vertices around the wire at each step along it, quads between rings and a fan closing
   each end. */
#include "coil.h"

#include <math.h>

#define COIL_PI 3.14159265358979323846

/* The helix's centre line at angle a (radians from its start), its unit tangent and the
   frame across it: n points away from the axis, b = t x n. */
static void helix_frame(const lava_coil *c, double a, double climb, double p[3], double t[3],
                        double n[3], double b[3])
{
    double cs = cos(a), sn = sin(a);
    p[0] = c->radius * cs;
    p[1] = c->wire + climb * a;
    p[2] = c->radius * sn;
    double d[3] = { -c->radius * sn, climb, c->radius * cs };
    double l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int i = 0; i < 3; i++)
        t[i] = d[i] / l;
    /* The outward direction less its part along t (the helix climbs). */
    double o[3] = { cs, 0.0, sn };
    double k = o[0] * t[0] + o[2] * t[2];
    for (int i = 0; i < 3; i++)
        n[i] = o[i] - k * t[i];
    l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    for (int i = 0; i < 3; i++)
        n[i] /= l;
    b[0] = t[1] * n[2] - t[2] * n[1];
    b[1] = t[2] * n[0] - t[0] * n[2];
    b[2] = t[0] * n[1] - t[1] * n[0];
}

static void push(lava_geometry *g, const double p[3], const double n[3])
{
    const float fp[3] = { (float)p[0], (float)p[1], (float)p[2] };
    const float fn[3] = { (float)n[0], (float)n[1], (float)n[2] };
    lava_geometry_push_vertex(g, fp, fn, 0.0f);
}

int lava_coil_build(const lava_theme *theme, lava_geometry *g)
{
    lava_geometry_clear(g);
    const lava_coil *c = &theme->coil;
    if (!(c->turns > 0.0) || !(c->radius > 0.0) || !(c->wire > 0.0))
        return 0;
    int rings = (int)ceil(c->turns * LAVA_COIL_RINGS_PER_TURN) + 1;
    double sweep = 2.0 * COIL_PI * c->turns;
    double climb = c->height > c->wire ? (c->height - c->wire) / sweep : 0.0;
    const uint32_t sides = LAVA_COIL_SIDES;
    uint32_t vertices = (uint32_t)rings * sides + 2 * (sides + 1);
    uint32_t indices = (uint32_t)(rings - 1) * sides * 6 + 2 * sides * 3;
    if (lava_geometry_reserve(g, vertices, indices) != 0)
        return -1;
    double p[3], t[3], n[3], b[3], q[3], d[3];
    for (int i = 0; i < rings; i++) {
        helix_frame(c, sweep * i / (rings - 1), climb, p, t, n, b);
        for (uint32_t j = 0; j < sides; j++) {
            double f = 2.0 * COIL_PI * j / sides;
            for (int k = 0; k < 3; k++) {
                d[k] = cos(f) * n[k] + sin(f) * b[k];
                q[k] = p[k] + c->wire * d[k];
            }
            push(g, q, d);
        }
    }
    /* Around the wire d turns from n towards b = t x n: a quad (i, j), (i, j + 1),
       (i + 1, j + 1) faces away from the wire's centre line. */
    for (uint32_t i = 0; i + 1 < (uint32_t)rings; i++)
        for (uint32_t j = 0; j < sides; j++) {
            uint32_t a = i * sides + j, a1 = i * sides + (j + 1) % sides;
            uint32_t up = a + sides, up1 = a1 + sides;
            lava_geometry_push_triangle(g, a, a1, up1);
            lava_geometry_push_triangle(g, a, up1, up);
        }
    /* The ends: a fan about each end's centre, facing along the tangent out of the tube. */
    for (int end = 0; end < 2; end++) {
        helix_frame(c, end ? sweep : 0.0, climb, p, t, n, b);
        double out[3] = { end ? t[0] : -t[0], end ? t[1] : -t[1], end ? t[2] : -t[2] };
        uint32_t first = (uint32_t)(end ? rings - 1 : 0) * sides;
        uint32_t centre = g->vertex_count;
        push(g, p, out);
        uint32_t rim = g->vertex_count;
        for (uint32_t j = 0; j < sides; j++) {
            const float *v = g->vertices[first + j].position;
            const double vp[3] = { v[0], v[1], v[2] };
            push(g, vp, out);
        }
        for (uint32_t j = 0; j < sides; j++) {
            uint32_t r0 = rim + j, r1 = rim + (j + 1) % sides;
            if (end)
                lava_geometry_push_triangle(g, centre, r0, r1);
            else
                lava_geometry_push_triangle(g, centre, r1, r0);
        }
    }
    return 0;
}
