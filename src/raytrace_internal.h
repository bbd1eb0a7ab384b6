/* What the ray tracer's files share (private to src/raytrace*.c): the world of triangles in
   a bounding-volume hierarchy, the wax's fields on grids, hits and shadow rays. */
#ifndef LAVA_RAYTRACE_INTERNAL_H
#define LAVA_RAYTRACE_INTERNAL_H

#include <math.h>

#include "raytrace.h"

/* What a triangle is part of. */
enum { RT_GLASS_OUTER, RT_GLASS_INNER, RT_BASE, RT_CAP, RT_COIL, RT_WAX };

typedef struct rt_tri {
    float p[3][3], n[3][3], temperature[3];
    uint32_t group;  /* the wax field it stands for, UINT32_MAX: none (smooth triangles) */
    uint16_t kind;
} rt_tri;

typedef struct rt_node {
    float lo[3], hi[3];
    uint32_t first, count; /* a leaf: its triangles; else count 0 and children first, +1 */
} rt_node;

/* One wax field (lava_surface_group_field) with its nodes in cells. */
typedef struct rt_field {
    const lava_surface_node *nodes;
    uint32_t own;         /* nodes [0, own) are the blob's, the rest press on it */
    float level, cell;
    float origin[3], inv_cell;
    int dims[3];
    uint32_t *start, *order;
} rt_field;

typedef struct rt_world {
    lava_bottle bottle;
    double thickness;
    rt_tri *tris;
    size_t tri_count, tri_cap;
    rt_node *nodes;
    uint32_t node_count;
    const lava_surface_fields *fields;
    rt_field *field;
    uint32_t field_count;
} rt_world;

typedef struct rt_hit {
    float t, p[3], n[3]; /* n: the outward normal of what was hit */
    float temperature;
    int kind;
    uint32_t group;
    float gap;           /* how far its triangles may lie from where it was solved */
} rt_hit;

/* A surface just crossed (entering: into what it bounds): its triangles nearer than t along
   the next ray, met the same way through, are not it. */
typedef struct rt_skip {
    int kind;
    uint32_t group;
    float t;
    int entering;
} rt_skip;

#define RT_WALL_GAP 0.03f
#define RT_FIELD_GAP 0.3f

static inline float rt_dot(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static inline void rt_cross(const float a[3], const float b[3], float out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static inline void rt_normalize(float v[3])
{
    float l = sqrtf(rt_dot(v, v));
    if (l > 0.0f)
        for (int k = 0; k < 3; k++)
            v[k] /= l;
}

/* Builds the world of the scene. 0, or -1 when out of memory (free it all the same). */
int rt_world_build(rt_world *w, const lava_trace_scene *scene);
void rt_world_free(rt_world *w);

/* The nearest hit along o + t d, t in (tmin, tmax): 1 and *hit, or 0. */
int rt_intersect(const rt_world *w, const float o[3], const float d[3], float tmin,
                 float tmax, const rt_skip *skip, rt_hit *hit);

/* A straight ray to a light dist away: 0 when the base, the cap or the coil stands in the
   way, else 1 and the length of it inside the wax. */
int rt_shadow(const rt_world *w, const float o[3], const float d[3], float dist,
              int start_in_wax, float *wax_length);

/* Whether p is inside the wax's triangles. */
int rt_inside_wax(const rt_world *w, const float p[3]);

/* Wax field g at p less its level (positive inside), its gradient and temperature. */
double rt_field_value(const rt_world *w, uint32_t g, const double p[3], double grad[3],
                      double *temperature);

#endif
