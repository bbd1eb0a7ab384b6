/* Wax that keeps its volume: the enclosed volume of a group's mesh and its slope with the
   level (for the level that encloses the group's wax), and each blob's level remembered from
   call to call so that one pass usually suffices. */
#include "surface_internal.h"

double lava_surface_group_volume(const lava_surface *s, uint32_t i0, double *slope)
{
    const lava_geometry *g = s->out;
    double v = 0.0, sl = 0.0;
    for (uint32_t i = i0; i + 2 < g->index_count; i += 3) {
        const uint32_t *t = &g->indices[i];
        const float *a = g->vertices[t[0]].position, *b = g->vertices[t[1]].position,
                    *c = g->vertices[t[2]].position;
        double u[3], w[3], n[3];
        for (int k = 0; k < 3; k++) {
            u[k] = (double)b[k] - a[k];
            w[k] = (double)c[k] - a[k];
        }
        n[0] = u[1] * w[2] - u[2] * w[1];
        n[1] = u[2] * w[0] - u[0] * w[2];
        n[2] = u[0] * w[1] - u[1] * w[0];
        /* Divergence theorem, about the first vertex's cell-sized neighbourhood: the signed
           tetrahedra from the origin. */
        v += (a[0] * (b[1] * (double)c[2] - b[2] * (double)c[1]) +
              a[1] * (b[2] * (double)c[0] - b[0] * (double)c[2]) +
              a[2] * (b[0] * (double)c[1] - b[1] * (double)c[0])) / 6.0;
        double area = 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        double inv = 0.0;
        for (int k = 0; k < 3; k++) {
            float gl = s->grad_len[t[k] - s->group_v0];
            inv += gl > 1e-12f ? 1.0 / gl : 0.0;
        }
        sl += area * inv / 3.0;
    }
    if (slope)
        *slope = -sl;
    return v;
}

float lava_surface_level_recall(const lava_surface *s, uint32_t id)
{
    const uint32_t *ids = s->level_id[0];
    uint32_t lo = 0, hi = s->level_count[0];
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (ids[mid] < id)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < s->level_count[0] && ids[lo] == id ? s->level_val[0][lo] : 0.0f;
}

int lava_surface_level_keep(lava_surface *s, uint32_t id, float level)
{
    size_t need = (size_t)s->level_count[1] + 1, cap = s->level_cap[1];
    void *p = s->level_id[1];
    if (surf_grow(&p, &cap, need, sizeof(uint32_t)) != 0)
        return -1;
    s->level_id[1] = p;
    p = s->level_val[1];
    if (surf_grow(&p, &s->level_cap[1], need, sizeof(float)) != 0)
        return -1;
    s->level_val[1] = p;
    s->level_id[1][s->level_count[1]] = id;
    s->level_val[1][s->level_count[1]++] = level;
    return 0;
}

void lava_surface_level_turn(lava_surface *s)
{
    /* Insertion sort by id: the groups of a frame come mostly in id order already. */
    uint32_t *ids = s->level_id[1];
    float *val = s->level_val[1];
    for (uint32_t i = 1; i < s->level_count[1]; i++) {
        uint32_t id = ids[i];
        float v = val[i];
        uint32_t j = i;
        for (; j > 0 && ids[j - 1] > id; j--) {
            ids[j] = ids[j - 1];
            val[j] = val[j - 1];
        }
        ids[j] = id;
        val[j] = v;
    }
    uint32_t *ti = s->level_id[0];
    float *tv = s->level_val[0];
    size_t tc = s->level_cap[0];
    s->level_id[0] = s->level_id[1];
    s->level_val[0] = s->level_val[1];
    s->level_cap[0] = s->level_cap[1];
    s->level_count[0] = s->level_count[1];
    s->level_id[1] = ti;
    s->level_val[1] = tv;
    s->level_cap[1] = tc;
    s->level_count[1] = 0;
}
