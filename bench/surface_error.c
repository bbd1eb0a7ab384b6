/* Surface error of the core's extractor on the one shape with a known answer: a lone ball,
   whose iso-surface is a sphere of radius lava_surface_iso_radius. Volume and two-sided
   Hausdorff distance against the grid's cell size. */
#include "bench.h"
#include "shape.h"

#include <math.h>
#include <string.h>

#include "geometry.h"
#include "surface.h"

#define BALL_SUPPORT 2.0        /* cm: a blob of a few particles' size */
#define SPHERE_SAMPLES 2000     /* points of the sphere checked against the mesh */

double bench_geometry_volume(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                             double centroid[3])
{
    /* Signed tetrahedra against the origin (divergence theorem); closed meshes only. */
    double vol = 0, c[3] = {0, 0, 0};
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        const float *a = v[idx[t]].position, *b = v[idx[t + 1]].position,
                    *d = v[idx[t + 2]].position;
        double six = a[0] * ((double)b[1] * d[2] - (double)b[2] * d[1]) -
                     a[1] * ((double)b[0] * d[2] - (double)b[2] * d[0]) +
                     a[2] * ((double)b[0] * d[1] - (double)b[1] * d[0]);
        vol += six / 6.0;
        for (int k = 0; k < 3; k++)
            c[k] += six / 6.0 * ((double)a[k] + b[k] + d[k]) / 4.0;
    }
    if (centroid)
        for (int k = 0; k < 3; k++)
            centroid[k] = vol != 0 ? c[k] / vol : 0;
    return vol;
}

static double dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Distance from p to triangle abc. */
static double point_triangle(const double p[3], const double a[3], const double b[3],
                             const double c[3])
{
    return sqrt(lava_shape_triangle_distance2(p, a, b, c));
}

static void corner(const lava_geometry *g, uint32_t i, double out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = g->vertices[i].position[k];
}

int bench_ball_errors(bench_ball_error *out, int max)
{
    static const double cells[] = {0.8, 0.4, 0.2, 0.1, 0.05};
    const lava_ball ball = {0.1f, 0.2f, 0.3f, (float)BALL_SUPPORT, 0.5f};
    const double centre[3] = {ball.x, ball.y, ball.z};
    double r = lava_surface_iso_radius(BALL_SUPPORT, LAVA_SURFACE_DEFAULT_THRESHOLD, 1.0);
    double exact = 4.0 / 3.0 * M_PI * r * r * r;
    lava_metaball_group group = {&ball, 1, 1};
    lava_surface *s = lava_surface_create();
    lava_geometry g = {0};
    int n = 0;
    for (size_t i = 0; s && i < sizeof cells / sizeof cells[0] && n < max; i++) {
        lava_surface_options so = lava_surface_options_default();
        so.cell_size = cells[i];
        if (lava_surface_build(s, &group, 1, &so, &g, NULL) != 0 || g.index_count == 0)
            continue;
        /* Mesh to sphere: vertices bound the far side (|p| is convex on a triangle), the
           distance from the centre to each triangle the near side. */
        double h = 0, a[3], b[3], c[3];
        for (uint32_t v = 0; v < g.vertex_count; v++) {
            corner(&g, v, a);
            double d[3] = {a[0] - centre[0], a[1] - centre[1], a[2] - centre[2]};
            h = fmax(h, fabs(sqrt(dot(d, d)) - r));
        }
        for (uint32_t t = 0; t + 2 < g.index_count; t += 3) {
            corner(&g, g.indices[t], a);
            corner(&g, g.indices[t + 1], b);
            corner(&g, g.indices[t + 2], c);
            h = fmax(h, r - point_triangle(centre, a, b, c));
        }
        /* Sphere to mesh: a Fibonacci lattice of points on the sphere. */
        for (int k = 0; k < SPHERE_SAMPLES; k++) {
            double z = 1.0 - (2.0 * k + 1.0) / SPHERE_SAMPLES, rho = sqrt(1.0 - z * z);
            double phi = k * M_PI * (3.0 - sqrt(5.0));
            double p[3] = {centre[0] + r * rho * cos(phi), centre[1] + r * rho * sin(phi),
                           centre[2] + r * z};
            double best = INFINITY;
            for (uint32_t t = 0; t + 2 < g.index_count; t += 3) {
                corner(&g, g.indices[t], a);
                corner(&g, g.indices[t + 1], b);
                corner(&g, g.indices[t + 2], c);
                best = fmin(best, point_triangle(p, a, b, c));
            }
            h = fmax(h, best);
        }
        double vol = bench_geometry_volume(g.vertices, g.indices, g.index_count, NULL);
        out[n++] = (bench_ball_error){cells[i], (vol - exact) / exact, h, g.index_count / 3};
    }
    lava_geometry_free(&g);
    lava_surface_destroy(s);
    return n;
}
