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
    l->wax_lit = 0.0f;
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

/* Layer j's optical depth at (x, z), bilinear over its cells' centres. */
static float layer_at(const float *od, int j, float fx, float fz)
{
    const float top = (float)(LAVA_LIGHT_ACROSS - 1);
    fx = fx < 0.0f ? 0.0f : fx > top ? top : fx;
    fz = fz < 0.0f ? 0.0f : fz > top ? top : fz;
    int x0 = (int)fx, z0 = (int)fz;
    int x1 = x0 < LAVA_LIGHT_ACROSS - 1 ? x0 + 1 : x0, z1 = z0 < LAVA_LIGHT_ACROSS - 1 ? z0 + 1 : z0;
    float tx = fx - (float)x0, tz = fz - (float)z0;
    float a = od[cell_index(x0, j, z0)] * (1.0f - tx) + od[cell_index(x1, j, z0)] * tx;
    float b = od[cell_index(x0, j, z1)] * (1.0f - tx) + od[cell_index(x1, j, z1)] * tx;
    return a * (1.0f - tz) + b * tz;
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
    /* Optical depth at each cell's centre, from the layer below along the line to the bulb
       (the occupancy is reused for it once read). */
    const float sigma = (float)(1.0 / light_depth);
    float *od = l->occupancy;
    double lit = 0.0, weight = 0.0, wax_sum = 0.0, wax_lit = 0.0, inside = 0.0;
    float prev_occ[LAVA_LIGHT_ACROSS * LAVA_LIGHT_ACROSS];
    float this_occ[LAVA_LIGHT_ACROSS * LAVA_LIGHT_ACROSS];
    for (int j = 0; j < LAVA_LIGHT_UP; j++) {
        float yc = l->lo[1] + ((float)j + 0.5f) * dy;
        float rise = yc - bulb[1];
        if (rise < 1e-3f)
            rise = 1e-3f;
        float ring = (float)lava_bottle_radius(bottle, yc);
        float glow = expf(-2.5f * yc / (float)height);
        for (int z = 0; z < LAVA_LIGHT_ACROSS; z++)
            for (int x = 0; x < LAVA_LIGHT_ACROSS; x++) {
                size_t c = cell_index(x, j, z);
                float occ = od[c] < 1.0f ? od[c] : 1.0f;
                this_occ[z * LAVA_LIGHT_ACROSS + x] = occ;
                float px = l->lo[0] + ((float)x + 0.5f) * cw, pz = l->lo[2] + ((float)z + 0.5f) * cw;
                float ox = px - bulb[0], oz = pz - bulb[2];
                float sec = sqrtf(ox * ox + oz * oz + rise * rise) / rise;
                float depth;
                if (j == 0) {
                    depth = sigma * sec * 0.5f * dy * occ;
                } else {
                    /* where the line to the bulb crosses the layer below */
                    float back = (rise - dy) / rise;
                    float qx = bulb[0] + ox * back, qz = bulb[2] + oz * back;
                    float fx = (qx - l->lo[0]) / cw - 0.5f, fz = (qz - l->lo[2]) / cw - 0.5f;
                    int ix = (int)floorf(fx + 0.5f), iz = (int)floorf(fz + 0.5f);
                    ix = ix < 0 ? 0 : ix >= LAVA_LIGHT_ACROSS ? LAVA_LIGHT_ACROSS - 1 : ix;
                    iz = iz < 0 ? 0 : iz >= LAVA_LIGHT_ACROSS ? LAVA_LIGHT_ACROSS - 1 : iz;
                    float below = prev_occ[iz * LAVA_LIGHT_ACROSS + ix];
                    depth = layer_at(od, j - 1, fx, fz) +
                            sigma * sec * dy * 0.5f * (below + occ);
                }
                od[c] = depth;
                float t = depth > 0.0f ? expf(-depth) : 1.0f;
                l->transmission[c] = (unsigned char)(t * 255.0f + 0.5f);
                if (px * px + pz * pz <= ring * ring) {
                    lit += glow * t;
                    weight += glow;
                    inside += 1.0;
                    wax_sum += occ;
                    wax_lit += occ * t;
                }
            }
        memcpy(prev_occ, this_occ, sizeof prev_occ);
    }
    l->output = weight > 0.0 ? (float)(lit / weight) : 1.0f;
    l->wax_lit = wax_sum > 0.0 ? (float)(wax_lit / wax_sum) : 0.0f;
    l->wax_share = inside > 0.0 ? (float)(wax_sum / inside) : 0.0f;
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
