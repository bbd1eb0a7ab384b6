/* The bulb's light past the wax: vertical sight lines through the wax's triangles give the
   wax's share of each cell of a coarse grid over the bottle; the light's optical depth is
   then carried up from the bulb, layer by layer, along the lines from the bulb. */
#include "lamp_light.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RAYS (LAVA_LIGHT_ACROSS * LAVA_LIGHT_RAYS_PER_CELL)
#define CELLS (LAVA_LIGHT_UP * LAVA_LIGHT_ACROSS * LAVA_LIGHT_ACROSS)

/* A sight line's crossing of the surface: its height, and +1 where the line leaves the wax
   going up (the triangle faces up) or -1 where it enters. */
struct lava_light_crossing {
    float y, leaves;
    uint32_t line;   /* k * RAYS + i */
};
typedef struct lava_light_crossing crossing;

static size_t cell_index(int x, int y, int z)
{
    return ((size_t)z * LAVA_LIGHT_UP + (size_t)y) * LAVA_LIGHT_ACROSS + (size_t)x;
}

/* The bare bulb's light: nothing in the way. */
static void bare(lava_lamp_light *l)
{
    memset(l->transmission, 255, sizeof l->transmission);
    l->output = 1.0f;
    l->wax_share = 0.0f;
}

/* The y component of (b - a) x (q - a) with q on the table's plane: twice the signed area of
   the triangle (a, b, q) seen from above. */
static float cross_y(const float a[3], const float b[3], float qx, float qz)
{
    return (b[2] - a[2]) * (qx - a[0]) - (b[0] - a[0]) * (qz - a[2]);
}

static float min3(float a, float b, float c)
{
    float m = a < b ? a : b;
    return m < c ? m : c;
}

static float max3(float a, float b, float c)
{
    float m = a > b ? a : b;
    return m > c ? m : c;
}

/* Appends the crossings of triangle (a, b, c) by the vertical sight lines, each with its
   line, to l->found (grown as needed). -1 out of memory. */
static int triangle_crossings(lava_lamp_light *l, const float *a, const float *b, const float *c,
                              float ray_step)
{
    float ny = cross_y(a, b, c[0], c[2]);
    if (ny * ny < 1e-24f)
        return 0;   /* seen edge on from above: no vertical line crosses it */
    int i0 = (int)ceilf((min3(a[0], b[0], c[0]) - l->lo[0]) / ray_step - 0.5f);
    int i1 = (int)floorf((max3(a[0], b[0], c[0]) - l->lo[0]) / ray_step - 0.5f);
    int k0 = (int)ceilf((min3(a[2], b[2], c[2]) - l->lo[2]) / ray_step - 0.5f);
    int k1 = (int)floorf((max3(a[2], b[2], c[2]) - l->lo[2]) / ray_step - 0.5f);
    i0 = i0 < 0 ? 0 : i0;
    k0 = k0 < 0 ? 0 : k0;
    i1 = i1 >= RAYS ? RAYS - 1 : i1;
    k1 = k1 >= RAYS ? RAYS - 1 : k1;
    for (int k = k0; k <= k1; k++) {
        float qz = l->lo[2] + ((float)k + 0.5f) * ray_step;
        for (int i = i0; i <= i1; i++) {
            float qx = l->lo[0] + ((float)i + 0.5f) * ray_step;
            float wa = cross_y(b, c, qx, qz), wb = cross_y(c, a, qx, qz),
                  wc = cross_y(a, b, qx, qz);
            int inside = ny > 0.0f ? (wa >= 0.0f && wb >= 0.0f && wc >= 0.0f)
                                   : (wa <= 0.0f && wb <= 0.0f && wc <= 0.0f);
            if (!inside)
                continue;
            if (l->found_count == l->found_cap) {
                size_t cap = l->found_cap ? 2 * l->found_cap : 4096;
                struct lava_light_crossing *grown = realloc(l->found, cap * sizeof *grown);
                if (!grown)
                    return -1;
                l->found = grown;
                l->found_cap = cap;
            }
            /* ny is the y of the face's outward normal (counter-clockwise seen from outside):
               facing up, the line leaves the wax there going up. */
            l->found[l->found_count++] = (crossing){ (wa * a[1] + wb * b[1] + wc * c[1]) / ny,
                                                     ny > 0.0f ? 1.0f : -1.0f,
                                                     (uint32_t)(k * RAYS + i) };
        }
    }
    return 0;
}

/* The wax's length in each layer along one sight line (crossings sorted in place), added to
   its cell's share with weight w. */
static void ray_occupancy(lava_lamp_light *l, crossing *x, uint32_t n, int cx, int cz, float dy,
                          float w)
{
    for (uint32_t i = 1; i < n; i++) {
        crossing v = x[i];
        uint32_t j = i;
        for (; j > 0 && x[j - 1].y > v.y; j--)
            x[j] = x[j - 1];
        x[j] = v;
    }
    int depth = 0;
    float enter = 0.0f;
    for (uint32_t i = 0; i < n; i++) {
        /* One crossing counted on two triangles (a line through their shared edge) is one. */
        if (i > 0 && x[i].leaves == x[i - 1].leaves && x[i].y - x[i - 1].y < 1e-5f)
            continue;
        if (x[i].leaves < 0.0f) {
            if (depth++ == 0)
                enter = x[i].y;
            continue;
        }
        if (depth == 0 || --depth > 0)
            continue;
        float y0 = (enter - l->lo[1]) / dy, y1 = (x[i].y - l->lo[1]) / dy;
        if (y0 < 0.0f)
            y0 = 0.0f;
        if (y1 > (float)LAVA_LIGHT_UP)
            y1 = (float)LAVA_LIGHT_UP;
        for (int j = (int)y0; j < LAVA_LIGHT_UP && (float)j < y1; j++) {
            float a = y0 > (float)j ? y0 : (float)j;
            float b = y1 < (float)(j + 1) ? y1 : (float)(j + 1);
            if (b > a)
                l->occupancy[cell_index(cx, j, cz)] += w * (b - a);
        }
    }
}

/* The wax's share of every cell from the triangles; -1 out of memory. */
static int measure_wax(lava_lamp_light *l, const lava_geometry *wax, float ray_step, float dy)
{
    if (!l->ray_start) {
        l->ray_start = calloc((size_t)RAYS * RAYS + 1, sizeof *l->ray_start);
        l->occupancy = malloc(CELLS * sizeof *l->occupancy);
        if (!l->ray_start || !l->occupancy)
            return -1;
    }
    l->found_count = 0;
    for (uint32_t t = 0; t + 2 < wax->index_count; t += 3)
        if (triangle_crossings(l, wax->vertices[wax->indices[t]].position,
                               wax->vertices[wax->indices[t + 1]].position,
                               wax->vertices[wax->indices[t + 2]].position, ray_step) != 0)
            return -1;
    /* Sorted by line (counting sort): each line's crossings together. */
    if (l->found_count > l->crossing_cap) {
        crossing *grown = realloc(l->crossing, l->found_count * sizeof *grown);
        if (!grown)
            return -1;
        l->crossing = grown;
        l->crossing_cap = l->found_count;
    }
    uint32_t *start = l->ray_start;
    memset(start, 0, ((size_t)RAYS * RAYS + 1) * sizeof *start);
    for (size_t f = 0; f < l->found_count; f++)
        start[l->found[f].line + 1]++;
    for (size_t r = 0; r < (size_t)RAYS * RAYS; r++)
        start[r + 1] += start[r];
    for (size_t f = 0; f < l->found_count; f++)
        l->crossing[start[l->found[f].line]++] = l->found[f];
    /* start[r] is now line r's end, line r - 1's start's successor: shift back */
    for (size_t r = (size_t)RAYS * RAYS; r > 0; r--)
        start[r] = start[r - 1];
    start[0] = 0;
    memset(l->occupancy, 0, CELLS * sizeof *l->occupancy);
    const float w = 1.0f / (float)(LAVA_LIGHT_RAYS_PER_CELL * LAVA_LIGHT_RAYS_PER_CELL);
    for (int k = 0; k < RAYS; k++)
        for (int i = 0; i < RAYS; i++) {
            size_t r = (size_t)k * RAYS + (size_t)i;
            if (start[r + 1] > start[r])
                ray_occupancy(l, l->crossing + start[r], start[r + 1] - start[r],
                              i / LAVA_LIGHT_RAYS_PER_CELL, k / LAVA_LIGHT_RAYS_PER_CELL, dy, w);
        }
    return 0;
}

/* exp(-d) for d in [0, EXP_RANGE), linearly between EXP_STEPS a unit: within 0.1 of a level
   of the 8-bit grid, at a tenth of expf's cost. */
#define EXP_RANGE LAVA_LIGHT_EXP_RANGE
#define EXP_STEPS LAVA_LIGHT_EXP_STEPS

static float fast_exp_minus(const float *table, float d)
{
    float f = d * EXP_STEPS;
    if (!(f < (float)(EXP_RANGE * EXP_STEPS)))
        return 0.0f;
    int i = (int)f;
    return table[i] + (table[i + 1] - table[i]) * (f - (float)i);
}

/* Where each column of a layer reads the layer below, along the lines from the bulb: its
   two neighbours' indices and weight across one axis (the grid is square about the axis),
   and the nearest. */
typedef struct layer_map {
    int i0[LAVA_LIGHT_ACROSS], i1[LAVA_LIGHT_ACROSS], nearest[LAVA_LIGHT_ACROSS];
    float w[LAVA_LIGHT_ACROSS];
} layer_map;

static void map_layer(layer_map *m, float lo, float cw, float bulb, float back)
{
    const float top = (float)(LAVA_LIGHT_ACROSS - 1);
    for (int x = 0; x < LAVA_LIGHT_ACROSS; x++) {
        float p = lo + ((float)x + 0.5f) * cw;
        float f = (bulb + (p - bulb) * back - lo) / cw - 0.5f;
        f = f < 0.0f ? 0.0f : f > top ? top : f;
        m->i0[x] = (int)f;
        m->i1[x] = m->i0[x] < LAVA_LIGHT_ACROSS - 1 ? m->i0[x] + 1 : m->i0[x];
        m->w[x] = f - (float)m->i0[x];
        m->nearest[x] = m->w[x] < 0.5f ? m->i0[x] : m->i1[x];
    }
}

/* The optical depth at each cell's centre, carried up from the layer below along the line
   to the bulb through the wax's share of the cells (l->occupancy, read in place), into the
   transmission and the lamp's output. */
static void carry_light(lava_lamp_light *l, const lava_bottle *bottle, const float bulb[3],
                        float sigma, float cw, float dy)
{
    enum { A = LAVA_LIGHT_ACROSS, LAYER = LAVA_LIGHT_ACROSS * LAVA_LIGHT_ACROSS };
    if (!l->exp_ready) {
        for (int i = 0; i <= EXP_RANGE * EXP_STEPS; i++)
            l->exp_table[i] = expf(-(float)i / EXP_STEPS);
        l->exp_ready = 1;
    }
    float height = l->hi[1] - l->lo[1];
    float spread[LAYER];   /* squared distance across from the bulb, each column */
    int in_bottle[LAYER];
    float od[2][LAYER], occ[2][LAYER];
    for (int z = 0; z < A; z++)
        for (int x = 0; x < A; x++) {
            float ox = l->lo[0] + ((float)x + 0.5f) * cw - bulb[0];
            float oz = l->lo[2] + ((float)z + 0.5f) * cw - bulb[2];
            spread[z * A + x] = ox * ox + oz * oz;
        }
    float lit = 0.0f, weight = 0.0f, wax_sum = 0.0f, inside = 0.0f;
    for (int j = 0; j < LAVA_LIGHT_UP; j++) {
        float *now = od[j & 1], *was = od[(j & 1) ^ 1];
        float *occ_now = occ[j & 1], *occ_was = occ[(j & 1) ^ 1];
        float yc = l->lo[1] + ((float)j + 0.5f) * dy;
        float rise = yc - bulb[1] > 1e-3f ? yc - bulb[1] : 1e-3f;
        float ring = (float)lava_bottle_radius(bottle, yc);
        float glow = expf(-2.5f * yc / height);
        layer_map mx, mz;
        float back = (rise - dy) / rise;
        map_layer(&mx, l->lo[0], cw, bulb[0], back);
        map_layer(&mz, l->lo[2], cw, bulb[2], back);
        for (int z = 0; z < A; z++)
            for (int x = 0; x < A; x++) {
                int k = z * A + x;
                float px = l->lo[0] + ((float)x + 0.5f) * cw;
                float pz = l->lo[2] + ((float)z + 0.5f) * cw;
                in_bottle[k] = px * px + pz * pz <= ring * ring;
                size_t c = cell_index(x, j, z);
                float o = l->occupancy[c] < 1.0f ? l->occupancy[c] : 1.0f;
                occ_now[k] = o;
                /* the path's length through the layer, dy times the line's secant */
                float step = sigma * dy * sqrtf(spread[k] + rise * rise) / rise;
                float depth;
                if (j == 0) {
                    depth = 0.5f * step * o;
                } else {
                    float wx = mx.w[x], wz = mz.w[z];
                    const float *r0 = was + mz.i0[z] * A, *r1 = was + mz.i1[z] * A;
                    float a = r0[mx.i0[x]] + (r0[mx.i1[x]] - r0[mx.i0[x]]) * wx;
                    float b = r1[mx.i0[x]] + (r1[mx.i1[x]] - r1[mx.i0[x]]) * wx;
                    float below = occ_was[mz.nearest[z] * A + mx.nearest[x]];
                    depth = a + (b - a) * wz + 0.5f * step * (below + o);
                }
                now[k] = depth;
                float t = depth > 0.0f ? fast_exp_minus(l->exp_table, depth) : 1.0f;
                l->transmission[c] = (unsigned char)(t * 255.0f + 0.5f);
                if (in_bottle[k]) {
                    lit += glow * t;
                    weight += glow;
                    inside += 1.0f;
                    wax_sum += o;
                }
            }
    }
    l->output = weight > 0.0f ? lit / weight : 1.0f;
    l->wax_share = inside > 0.0f ? wax_sum / inside : 0.0f;
}

int lava_lamp_light_build(lava_lamp_light *l, const lava_geometry *wax, const lava_bottle *bottle,
                          const float bulb[3], double light_depth)
{
    l->serial++;
    double rmax = bottle->max_radius > 0.0 ? bottle->max_radius : 1.0;
    double height = bottle->height > 0.0 ? bottle->height : 1.0;
    l->lo[0] = l->lo[2] = (float)-rmax;
    l->hi[0] = l->hi[2] = (float)rmax;
    l->lo[1] = 0.0f;
    l->hi[1] = (float)height;
    const float cw = (float)(2.0 * rmax / LAVA_LIGHT_ACROSS);
    const float dy = (float)(height / LAVA_LIGHT_UP);
    if (!wax || wax->index_count < 3 || !(light_depth > 0.0)) {
        bare(l);
        return 0;
    }
    if (measure_wax(l, wax, cw / LAVA_LIGHT_RAYS_PER_CELL, dy) != 0) {
        bare(l);
        return -1;
    }
    carry_light(l, bottle, bulb, (float)(1.0 / light_depth), cw, dy);
    return 0;
}

void lava_lamp_light_free(lava_lamp_light *l)
{
    free(l->ray_start);
    free(l->found);
    free(l->crossing);
    free(l->occupancy);
    memset(l, 0, sizeof *l);
}
