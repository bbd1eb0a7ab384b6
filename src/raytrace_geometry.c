/* The ray tracer's geometry: every surface as triangles in one bounding-volume hierarchy (so
   one walk finds the nearest thing a ray meets), then the hit moved onto the surface the
   triangles stand for: the glass's walls solved on the theme's radius, the wax's on its field
   (raytrace_internal.h). */
#include "raytrace_internal.h"

#include <stdlib.h>
#include <string.h>

#define BVH_LEAF 4
#define BVH_STACK 64
/* The glass's closed ends lie under the base and the cap, which are what a ray meets there. */
#define END_CAP_NORMAL 0.9f

static void tri_bounds(const rt_tri *t, float lo[3], float hi[3])
{
    for (int k = 0; k < 3; k++) {
        float a = t->p[0][k], b = t->p[1][k], c = t->p[2][k];
        lo[k] = fminf(a, fminf(b, c));
        hi[k] = fmaxf(a, fmaxf(b, c));
    }
}

static int add_geometry(rt_world *w, const lava_geometry *g, uint32_t first, uint32_t end,
                        int kind, int skip_ends)
{
    if (!g || !g->indices)
        return 0;
    end = end > g->index_count ? g->index_count : end;
    size_t need = w->tri_count + (end - first) / 3;
    if (need > w->tri_cap) {
        size_t cap = w->tri_cap ? w->tri_cap : 1024;
        while (cap < need)
            cap *= 2;
        rt_tri *p = realloc(w->tris, cap * sizeof *p);
        if (!p)
            return -1;
        w->tris = p;
        w->tri_cap = cap;
    }
    for (uint32_t i = first; i + 2 < end; i += 3) {
        rt_tri t;
        for (int c = 0; c < 3; c++) {
            const lava_vertex *v = &g->vertices[g->indices[i + c]];
            memcpy(t.p[c], v->position, sizeof t.p[c]);
            memcpy(t.n[c], v->normal, sizeof t.n[c]);
            t.temperature[c] = v->temperature;
        }
        if (skip_ends && fabsf(t.n[0][1]) > END_CAP_NORMAL && fabsf(t.n[1][1]) > END_CAP_NORMAL &&
            fabsf(t.n[2][1]) > END_CAP_NORMAL)
            continue;
        t.kind = (uint16_t)kind;
        t.group = UINT32_MAX;
        w->tris[w->tri_count++] = t;
    }
    return 0;
}

/* Node n covers tris [first, first + count); splits at the middle of the centroids' longest
   extent, or in half by count when they all fall on one side. */
static int bvh_build(rt_world *w, uint32_t n, uint32_t first, uint32_t count, int depth)
{
    rt_node *node = &w->nodes[n];
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    float clo[3] = {INFINITY, INFINITY, INFINITY}, chi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = first; i < first + count; i++) {
        float a[3], b[3];
        tri_bounds(&w->tris[i], a, b);
        for (int k = 0; k < 3; k++) {
            lo[k] = fminf(lo[k], a[k]);
            hi[k] = fmaxf(hi[k], b[k]);
            float c = 0.5f * (a[k] + b[k]);
            clo[k] = fminf(clo[k], c);
            chi[k] = fmaxf(chi[k], c);
        }
    }
    memcpy(node->lo, lo, sizeof lo);
    memcpy(node->hi, hi, sizeof hi);
    if (count <= BVH_LEAF || depth >= BVH_STACK - 2) {
        node->first = first;
        node->count = count;
        return 0;
    }
    int axis = 0;
    for (int k = 1; k < 3; k++)
        if (chi[k] - clo[k] > chi[axis] - clo[axis])
            axis = k;
    float mid = 0.5f * (clo[axis] + chi[axis]);
    uint32_t i = first, j = first + count;
    while (i < j) {
        float a[3], b[3];
        tri_bounds(&w->tris[i], a, b);
        if (0.5f * (a[axis] + b[axis]) < mid) {
            i++;
        } else {
            rt_tri t = w->tris[i];
            w->tris[i] = w->tris[--j];
            w->tris[j] = t;
        }
    }
    uint32_t left = i - first;
    if (left == 0 || left == count)
        left = count / 2;
    uint32_t l = w->node_count, r = l + 1;
    w->node_count += 2;
    node->first = l;
    node->count = 0;
    if (bvh_build(w, l, first, left, depth + 1) != 0)
        return -1;
    return bvh_build(w, r, first + left, count - left, depth + 1);
}

/* Each wax field's nodes in a grid of cells as wide as its widest support, so that the field
   at a point sums only the nodes of the 27 cells about it. */
static int field_grid(rt_world *w, uint32_t g)
{
    const lava_surface_group_field *f = &w->fields->groups[g];
    const lava_surface_node *nodes = w->fields->nodes + f->first;
    uint32_t n = f->own_count + f->other_count;
    rt_field *rf = &w->field[g];
    rf->level = f->level;
    rf->cell = f->cell;
    rf->own = f->own_count;
    rf->nodes = nodes;
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    float rmax = 1e-3f;
    for (uint32_t i = 0; i < n; i++) {
        const float q[3] = {nodes[i].x, nodes[i].y, nodes[i].z};
        for (int k = 0; k < 3; k++) {
            lo[k] = fminf(lo[k], q[k]);
            hi[k] = fmaxf(hi[k], q[k]);
        }
        rmax = fmaxf(rmax, nodes[i].radius);
    }
    if (n == 0) {
        rf->dims[0] = rf->dims[1] = rf->dims[2] = 0;
        return 0;
    }
    long cells = 1;
    for (int k = 0; k < 3; k++) {
        rf->origin[k] = lo[k] - rmax;
        rf->dims[k] = (int)((hi[k] - lo[k] + 2.0f * rmax) / rmax) + 1;
        cells *= rf->dims[k];
    }
    rf->inv_cell = 1.0f / rmax;
    rf->start = calloc((size_t)cells + 1, sizeof *rf->start);
    rf->order = malloc((size_t)n * sizeof *rf->order);
    if (!rf->start || !rf->order)
        return -1;
    uint32_t *cell_of = malloc((size_t)n * sizeof *cell_of);
    if (!cell_of)
        return -1;
    for (uint32_t i = 0; i < n; i++) {
        const float q[3] = {nodes[i].x, nodes[i].y, nodes[i].z};
        int c[3];
        for (int k = 0; k < 3; k++)
            c[k] = (int)((q[k] - rf->origin[k]) * rf->inv_cell);
        cell_of[i] = (uint32_t)((c[2] * rf->dims[1] + c[1]) * rf->dims[0] + c[0]);
        rf->start[cell_of[i] + 1]++;
    }
    for (long c = 0; c < cells; c++)
        rf->start[c + 1] += rf->start[c];
    uint32_t *fill = malloc((size_t)cells * sizeof *fill);
    if (!fill) {
        free(cell_of);
        return -1;
    }
    memcpy(fill, rf->start, (size_t)cells * sizeof *fill);
    for (uint32_t i = 0; i < n; i++)
        rf->order[fill[cell_of[i]]++] = i;
    free(fill);
    free(cell_of);
    return 0;
}

int rt_world_build(rt_world *w, const lava_trace_scene *sc)
{
    memset(w, 0, sizeof *w);
    w->bottle = sc->theme->bottle;
    w->thickness = sc->theme->glass_thickness > 0.0 ? sc->theme->glass_thickness : 0.0;
    const lava_lamp_geometry *l = sc->lamp;
    if (l && (add_geometry(w, &l->glass, 0, l->glass.index_count, RT_GLASS_OUTER, 1) != 0 ||
              add_geometry(w, &l->liquid, 0, l->liquid.index_count, RT_GLASS_INNER, 1) != 0 ||
              add_geometry(w, &l->base, 0, l->base.index_count, RT_BASE, 0) != 0 ||
              add_geometry(w, &l->cap, 0, l->cap.index_count, RT_CAP, 0) != 0 ||
              add_geometry(w, &l->coil, 0, l->coil.index_count, RT_COIL, 0) != 0))
        return -1;
    const lava_geometry *wax = sc->wax;
    const lava_surface_fields *f = sc->fields && !sc->fields->out_of_memory ? sc->fields : NULL;
    if (wax && wax->index_count) {
        /* The triangles before the first field's are the backend's own meshes. */
        uint32_t mesh_end = wax->index_count;
        if (f && f->group_count)
            mesh_end = f->groups[0].index_first;
        if (add_geometry(w, wax, 0, mesh_end, RT_WAX, 0) != 0)
            return -1;
        if (f) {
            w->fields = f;
            w->field = calloc(f->group_count ? f->group_count : 1, sizeof *w->field);
            if (!w->field)
                return -1;
            w->field_count = f->group_count;
            for (uint32_t g = 0; g < f->group_count; g++) {
                size_t before = w->tri_count;
                if (add_geometry(w, wax, f->groups[g].index_first, f->groups[g].index_end,
                                 RT_WAX, 0) != 0 ||
                    field_grid(w, g) != 0)
                    return -1;
                for (size_t i = before; i < w->tri_count; i++)
                    w->tris[i].group = g;
            }
        }
    }
    w->nodes = malloc((2 * (w->tri_count ? w->tri_count : 1)) * sizeof *w->nodes);
    if (!w->nodes)
        return -1;
    w->node_count = 1;
    if (w->tri_count == 0) {
        w->nodes[0] = (rt_node){{INFINITY, INFINITY, INFINITY}, {-INFINITY, -INFINITY, -INFINITY},
                                0, 0};
        return 0;
    }
    return bvh_build(w, 0, 0, (uint32_t)w->tri_count, 0);
}

void rt_world_free(rt_world *w)
{
    for (uint32_t g = 0; g < w->field_count; g++) {
        free(w->field[g].start);
        free(w->field[g].order);
    }
    free(w->field);
    free(w->tris);
    free(w->nodes);
    memset(w, 0, sizeof *w);
}

static int box_hit(const rt_node *n, const float o[3], const float inv[3], float tmax,
                   float *tnear)
{
    float t0 = 0.0f, t1 = tmax;
    for (int k = 0; k < 3; k++) {
        float a = (n->lo[k] - o[k]) * inv[k], b = (n->hi[k] - o[k]) * inv[k];
        if (a > b) {
            float t = a;
            a = b;
            b = t;
        }
        t0 = a > t0 ? a : t0;
        t1 = b < t1 ? b : t1;
        if (t0 > t1)
            return 0;
    }
    *tnear = t0;
    return 1;
}

/* Möller-Trumbore: the ray's parameter and the barycentrics (u, v) of the hit, or 0. */
static int tri_hit(const rt_tri *t, const float o[3], const float d[3], float tmin, float tmax,
                   float *th, float *uh, float *vh)
{
    float e1[3], e2[3], pv[3], tv[3], qv[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = t->p[1][k] - t->p[0][k];
        e2[k] = t->p[2][k] - t->p[0][k];
    }
    rt_cross(d, e2, pv);
    float det = rt_dot(e1, pv);
    if (fabsf(det) < 1e-12f)
        return 0;
    float inv = 1.0f / det;
    for (int k = 0; k < 3; k++)
        tv[k] = o[k] - t->p[0][k];
    float u = rt_dot(tv, pv) * inv;
    if (u < 0.0f || u > 1.0f)
        return 0;
    rt_cross(tv, e1, qv);
    float v = rt_dot(d, qv) * inv;
    if (v < 0.0f || u + v > 1.0f)
        return 0;
    float tt = rt_dot(e2, qv) * inv;
    if (!(tt > tmin && tt < tmax))
        return 0;
    *th = tt;
    *uh = u;
    *vh = v;
    return 1;
}

/* Walks the hierarchy; each triangle hit goes to visit, which returns the new tmax (the same
   one to collect every hit). */
typedef float rt_visit_fn(void *user, const rt_tri *t, float th, float u, float v);

static void bvh_walk(const rt_world *w, const float o[3], const float d[3], float tmin,
                     float tmax, rt_visit_fn *visit, void *user)
{
    if (w->tri_count == 0)
        return;
    float inv[3];
    for (int k = 0; k < 3; k++)
        inv[k] = 1.0f / (fabsf(d[k]) > 1e-20f ? d[k] : copysignf(1e-20f, d[k]));
    /* Nodes waiting, each with where the ray enters its box: one passed by a nearer hit
       since it was pushed is dropped unopened. */
    uint32_t stack[BVH_STACK];
    float enter[BVH_STACK];
    int top = 0;
    float t0;
    if (!box_hit(&w->nodes[0], o, inv, tmax, &t0))
        return;
    stack[top] = 0;
    enter[top++] = t0;
    while (top > 0) {
        top--;
        if (enter[top] > tmax)
            continue;
        const rt_node *n = &w->nodes[stack[top]];
        if (n->count) {
            for (uint32_t i = n->first; i < n->first + n->count; i++) {
                float th, u, v;
                if (tri_hit(&w->tris[i], o, d, tmin, tmax, &th, &u, &v))
                    tmax = visit(user, &w->tris[i], th, u, v);
            }
            continue;
        }
        if (top + 2 > BVH_STACK)
            continue;
        /* The nearer child is walked first, so that its hits shorten the farther's. */
        float ta, tb;
        int ha = box_hit(&w->nodes[n->first], o, inv, tmax, &ta),
            hb = box_hit(&w->nodes[n->first + 1], o, inv, tmax, &tb);
        if (ha && hb) {
            int a_first = ta <= tb;
            stack[top] = n->first + (a_first ? 1u : 0u);
            enter[top++] = a_first ? tb : ta;
            stack[top] = n->first + (a_first ? 0u : 1u);
            enter[top++] = a_first ? ta : tb;
        } else if (ha || hb) {
            stack[top] = n->first + (ha ? 0u : 1u);
            enter[top++] = ha ? ta : tb;
        }
    }
}

typedef struct nearest {
    const rt_tri *tri;
    float t, u, v;
    const rt_skip *skip;
    const float *d;
} nearest;

static float visit_nearest(void *user, const rt_tri *t, float th, float u, float v)
{
    nearest *n = user;
    /* The triangles of a surface just crossed lie within its gap of where it was solved:
       meeting them there again, the same way through, is meeting the same surface twice. */
    if (n->skip && t->kind == n->skip->kind && t->group == n->skip->group && th < n->skip->t) {
        float e1[3], e2[3], face[3];
        for (int k = 0; k < 3; k++) {
            e1[k] = t->p[1][k] - t->p[0][k];
            e2[k] = t->p[2][k] - t->p[0][k];
        }
        rt_cross(e1, e2, face);
        if ((rt_dot(face, n->d) < 0.0f) == n->skip->entering)
            return n->t;
    }
    n->tri = t;
    n->t = th;
    n->u = u;
    n->v = v;
    return th;
}

/* ---- Exact surfaces ------------------------------------------------------------------------ */

static double bottle_radius_slope(const lava_bottle *b, double y, double *slope)
{
    double t = b->height > 0.0 ? y / b->height : 0.0;
    t = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
    double r = 0.0, dr = 0.0;
    for (int i = b->degree; i >= 0; i--) {
        dr = dr * t + r;
        r = r * t + b->coeff[i];
    }
    *slope = b->height > 0.0 ? dr / b->height : 0.0;
    return r;
}

/* The glass's wall as an implicit function: distance from the axis less the wall's radius
   (the inner wall's, or the outer's), and its gradient. */
static double wall_value(const rt_world *w, int outer, const double p[3], double g[3])
{
    double slope, r = bottle_radius_slope(&w->bottle, p[1], &slope);
    if (outer)
        r += w->thickness;
    double rho = sqrt(p[0] * p[0] + p[2] * p[2]);
    if (g) {
        double inv = rho > 1e-12 ? 1.0 / rho : 0.0;
        g[0] = p[0] * inv;
        g[1] = -slope;
        g[2] = p[2] * inv;
    }
    return rho - r;
}

double rt_field_value(const rt_world *w, uint32_t g, const double p[3], double grad[3],
                      double *temperature)
{
    const rt_field *f = &w->field[g];
    double own = 0.0, other = 0.0, og[3] = {0, 0, 0}, tg[3] = {0, 0, 0}, ts = 0.0;
    int c[3], near = f->dims[0] > 0;
    for (int k = 0; k < 3 && near; k++) {
        double at = floor((p[k] - f->origin[k]) * f->inv_cell);
        near = at >= -1.0 && at <= f->dims[k];  /* else no node's support reaches p */
        c[k] = near ? (int)at : 0;
    }
    if (near) {
        for (int dz = -1; dz <= 1; dz++) {
            int z = c[2] + dz;
            if (z < 0 || z >= f->dims[2])
                continue;
            for (int dy = -1; dy <= 1; dy++) {
                int y = c[1] + dy;
                if (y < 0 || y >= f->dims[1])
                    continue;
                for (int dx = -1; dx <= 1; dx++) {
                    int x = c[0] + dx;
                    if (x < 0 || x >= f->dims[0])
                        continue;
                    uint32_t cell = (uint32_t)((z * f->dims[1] + y) * f->dims[0] + x);
                    for (uint32_t i = f->start[cell]; i < f->start[cell + 1]; i++) {
                        uint32_t m = f->order[i];
                        const lava_surface_node *q = &f->nodes[m];
                        double e[3] = {p[0] - q->x, p[1] - q->y, p[2] - q->z};
                        double inv = 1.0 / ((double)q->radius * q->radius);
                        double a = 1.0 - (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]) * inv;
                        if (!(a > 0.0))
                            continue;
                        double k3 = a * a * a * q->weight, dk = -6.0 * inv * a * a * q->weight;
                        if (m < f->own) {
                            own += k3;
                            ts += k3 * q->temperature;
                            for (int k = 0; k < 3; k++)
                                tg[k] += dk * e[k];
                        } else {
                            other += k3;
                            for (int k = 0; k < 3; k++)
                                og[k] += dk * e[k];
                        }
                    }
                }
            }
        }
    }
    /* As the extractor: the group's own field less level * max(0, other - 1), over level. */
    double value = own - f->level, press = other > 1.0 ? f->level : 0.0;
    value -= press * (other - 1.0);
    if (grad)
        for (int k = 0; k < 3; k++)
            grad[k] = tg[k] - press * og[k];
    if (temperature)
        *temperature = own > 0.0 ? ts / own : 0.0;
    return value;
}

/* Moves a hit at t (found on triangles standing for an implicit surface) onto the surface:
   the root of the function within `reach` of t along the ray, by bisection. The function is
   negative on the side named by `negative_inside`; 0 when no root is in reach (t is kept). */
typedef double rt_implicit_fn(const rt_world *w, int which, const double p[3], double g[3]);

static double implicit_wall(const rt_world *w, int which, const double p[3], double g[3])
{
    return wall_value(w, which, p, g);
}

static double implicit_field(const rt_world *w, int which, const double p[3], double g[3])
{
    return rt_field_value(w, (uint32_t)which, p, g, NULL);
}

static int refine(const rt_world *w, rt_implicit_fn *fn, int which, const float o[3],
                  const float d[3], float t, float reach, float tmin, double *root)
{
    double lo = t - reach, hi = t + reach;
    lo = lo < tmin ? tmin : lo;
    double p[3];
    for (int k = 0; k < 3; k++)
        p[k] = o[k] + lo * d[k];
    double flo = fn(w, which, p, NULL);
    /* Steps across the reach find the first crossing, not merely some crossing; then
       regula falsi (the Illinois variant: the end kept twice has its value halved) takes
       the bracket to a millionth of the reach in a few steps. */
    const int steps = 6;
    double a = lo, fa = flo;
    for (int s = 1; s <= steps; s++) {
        double b = lo + (hi - lo) * s / steps;
        for (int k = 0; k < 3; k++)
            p[k] = o[k] + b * d[k];
        double fb = fn(w, which, p, NULL);
        if ((fa < 0.0) != (fb < 0.0)) {
            int kept = 0;
            double m = 0.5 * (a + b);
            for (int i = 0; i < 32 && b - a > 1e-6 * reach; i++) {
                m = (a * fb - b * fa) / (fb - fa);
                if (!(m > a && m < b))
                    m = 0.5 * (a + b);
                for (int k = 0; k < 3; k++)
                    p[k] = o[k] + m * d[k];
                double fm = fn(w, which, p, NULL);
                if ((fm < 0.0) == (fa < 0.0)) {
                    a = m;
                    fa = fm;
                    if (kept == -1)
                        fb *= 0.5;
                    kept = -1;
                } else {
                    b = m;
                    fb = fm;
                    if (kept == 1)
                        fa *= 0.5;
                    kept = 1;
                }
            }
            *root = m;
            return 1;
        }
        a = b;
        fa = fb;
    }
    return 0;
}

int rt_intersect(const rt_world *w, const float o[3], const float d[3], float tmin,
                 float tmax, const rt_skip *skip, rt_hit *hit)
{
    nearest n = {NULL, tmax, 0, 0, skip, d};
    bvh_walk(w, o, d, tmin, tmax, visit_nearest, &n);
    if (!n.tri)
        return 0;
    const rt_tri *t = n.tri;
    float wb = 1.0f - n.u - n.v;
    double tt = n.t;
    double g[3] = {0, 0, 0};
    int have_g = 0;
    hit->temperature = wb * t->temperature[0] + n.u * t->temperature[1] + n.v * t->temperature[2];
    if (t->kind == RT_GLASS_OUTER || t->kind == RT_GLASS_INNER) {
        int outer = t->kind == RT_GLASS_OUTER;
        double root;
        if (refine(w, implicit_wall, outer, o, d, n.t, 0.05f, tmin, &root))
            tt = root;
        double p[3] = {o[0] + tt * d[0], o[1] + tt * d[1], o[2] + tt * d[2]};
        wall_value(w, outer, p, g);
        have_g = 1;
    } else if (t->kind == RT_WAX && t->group != UINT32_MAX) {
        const rt_field *f = &w->field[t->group];
        double root, temperature;
        if (refine(w, implicit_field, (int)t->group, o, d, n.t, 1.5f * f->cell, tmin, &root))
            tt = root;
        double p[3] = {o[0] + tt * d[0], o[1] + tt * d[1], o[2] + tt * d[2]};
        rt_field_value(w, t->group, p, g, &temperature);
        /* The field falls outwards: its outward normal is against the gradient. */
        for (int k = 0; k < 3; k++)
            g[k] = -g[k];
        hit->temperature = (float)temperature;
        have_g = 1;
    }
    float nn[3];
    for (int k = 0; k < 3; k++)
        nn[k] = wb * t->n[0][k] + n.u * t->n[1][k] + n.v * t->n[2][k];
    double len = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
    if (have_g && len > 1e-12 && isfinite(len)) {
        float gn[3] = {(float)(g[0] / len), (float)(g[1] / len), (float)(g[2] / len)};
        /* A field that points the triangles' way round is the one they stand for. */
        if (rt_dot(gn, nn) > 0.0f)
            memcpy(nn, gn, sizeof nn);
    }
    rt_normalize(nn);
    hit->t = (float)tt;
    for (int k = 0; k < 3; k++) {
        hit->p[k] = o[k] + hit->t * d[k];
        hit->n[k] = nn[k];
    }
    hit->kind = t->kind;
    hit->group = t->group;
    /* How far the triangles may lie from the surface solved: the lathe's chords sag under
       0.01 cm; the extractor's vertices lie within a few hundredths of a cell of the
       field's surface, more where the glass pressed them. */
    hit->gap = t->kind == RT_GLASS_OUTER || t->kind == RT_GLASS_INNER ? RT_WALL_GAP
               : t->kind == RT_WAX && t->group != UINT32_MAX ? RT_FIELD_GAP * w->field[t->group].cell
                                                             : 0.0f;
    return 1;
}

/* ---- Shadow rays ---------------------------------------------------------------------------- */

#define RT_SHADOW_CROSSINGS 64
#define RT_FAR 1e5f

typedef struct along {
    float wax_t[RT_SHADOW_CROSSINGS];
    float end;
    int count;
    int blocked;
} along;

static float visit_along(void *user, const rt_tri *t, float th, float u, float v)
{
    (void)u;
    (void)v;
    along *a = user;
    if (t->kind == RT_BASE || t->kind == RT_CAP || t->kind == RT_COIL) {
        a->blocked = 1;
        return 0.0f; /* nothing nearer matters */
    }
    if (t->kind == RT_WAX && a->count < RT_SHADOW_CROSSINGS)
        a->wax_t[a->count++] = th;
    return a->end;
}

int rt_shadow(const rt_world *w, const float o[3], const float d[3], float dist,
              int start_in_wax, float *wax_length)
{
    along a;
    a.count = 0;
    a.blocked = 0;
    a.end = dist;
    bvh_walk(w, o, d, 1e-4f, dist, visit_along, &a);
    if (a.blocked)
        return 0;
    /* Insertion sort: few crossings. */
    for (int i = 1; i < a.count; i++)
        for (int j = i; j > 0 && a.wax_t[j] < a.wax_t[j - 1]; j--) {
            float t = a.wax_t[j];
            a.wax_t[j] = a.wax_t[j - 1];
            a.wax_t[j - 1] = t;
        }
    /* Crossings alternate out and in (blobs pressed together meet on one face each, so an
       odd run still reads as inside). */
    int inside = start_in_wax;
    float from = 0.0f, len = 0.0f;
    for (int i = 0; i < a.count; i++) {
        if (inside)
            len += a.wax_t[i] - from;
        inside = !inside;
        from = a.wax_t[i];
    }
    if (inside)
        len += dist - from;
    *wax_length = len;
    return 1;
}

static float visit_wax(void *user, const rt_tri *t, float th, float u, float v)
{
    (void)th;
    (void)u;
    (void)v;
    if (t->kind == RT_WAX)
        ++*(int *)user;
    return RT_FAR;
}

int rt_inside_wax(const rt_world *w, const float p[3])
{
    /* Parity of the wax's faces crossed straight up from p. */
    const float up[3] = {0.0f, 1.0f, 0.0f};
    int crossings = 0;
    bvh_walk(w, p, up, 1e-4f, RT_FAR, visit_wax, &crossings);
    return crossings % 2 == 1;
}
