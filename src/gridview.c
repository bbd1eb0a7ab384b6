/* The surface grid as wire lines (G): cells found from the surface's own triangles, so the
   view needs nothing from the extractor beyond its cell size. */
#include "gridview.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define GRID_RGB {0.35f, 0.75f, 0.9f}
#define CELL_BIAS (1 << 20)             /* cell coordinates packed 21 bits each, biased */

static uint64_t cell_key(int64_t i, int64_t j, int64_t k)
{
    return (uint64_t)(i + CELL_BIAS) << 42 | (uint64_t)(j + CELL_BIAS) << 21 |
           (uint64_t)(k + CELL_BIAS);
}

static uint64_t mix(uint64_t k)
{
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    return k;
}

static int reserve_lines(lava_grid_view *g, uint32_t more)
{
    if (g->line_count + (uint64_t)more <= g->line_capacity)
        return 0;
    uint64_t cap = g->line_capacity ? g->line_capacity : 1024;
    while (cap < g->line_count + (uint64_t)more)
        cap *= 2;
    if (cap > UINT32_MAX)
        return -1;
    lava_diag_line *l = realloc(g->lines, cap * sizeof *l);
    if (!l)
        return -1;
    g->lines = l;
    g->line_capacity = (uint32_t)cap;
    return 0;
}

/* A set with room for twice `cells` keys, emptied; 0 is the empty slot (no key is 0). */
static int reset_set(lava_grid_view *g, uint32_t cells)
{
    uint32_t cap = 1024;
    while (cap < 2u * cells && cap < (1u << 30))
        cap *= 2;
    if (cap > g->cell_capacity) {
        uint64_t *c = realloc(g->cells, (size_t)cap * sizeof *c);
        if (!c)
            return -1;
        g->cells = c;
        g->cell_capacity = cap;
    }
    memset(g->cells, 0, (size_t)g->cell_capacity * sizeof *g->cells);
    return 0;
}

/* 1 if the key was new (and is now in), 0 if it was there. */
static int insert(lava_grid_view *g, uint64_t key)
{
    uint32_t mask = g->cell_capacity - 1;
    for (uint32_t h = (uint32_t)mix(key) & mask;; h = (h + 1) & mask) {
        if (g->cells[h] == key)
            return 0;
        if (g->cells[h] == 0) {
            g->cells[h] = key;
            return 1;
        }
    }
}

int lava_grid_view_build(lava_grid_view *g, const lava_geometry *wax, uint32_t first_index,
                         double cell, const lava_diag_line *extra, uint32_t extra_count,
                         uint32_t max_cells)
{
    g->line_count = 0;
    g->cell_count = 0;
    g->capped = 0;
    if (reserve_lines(g, extra_count) != 0)
        return -1;
    if (extra_count)
        memcpy(g->lines, extra, extra_count * sizeof *extra);
    g->line_count = extra_count;
    if (!wax || !(cell > 0.0) || !isfinite(cell) || first_index >= wax->index_count)
        return 0;
    uint32_t triangles = (wax->index_count - first_index) / 3;
    uint32_t most = triangles < max_cells ? triangles : max_cells;
    if (reset_set(g, most) != 0)
        return -1;
    const float rgb[3] = GRID_RGB;
    for (uint32_t t = first_index; t + 2 < wax->index_count; t += 3) {
        double c[3] = {0.0, 0.0, 0.0};
        for (int v = 0; v < 3; v++) {
            uint32_t index = wax->indices[t + v];
            if (index >= wax->vertex_count)
                goto next;
            for (int a = 0; a < 3; a++)
                c[a] += wax->vertices[index].position[a] / 3.0;
        }
        int64_t ijk[3];
        for (int a = 0; a < 3; a++) {
            double f = floor(c[a] / cell);
            if (!(fabs(f) < CELL_BIAS - 1))
                goto next;
            ijk[a] = (int64_t)f;
        }
        if (!insert(g, cell_key(ijk[0], ijk[1], ijk[2])))
            continue;
        if (g->cell_count == max_cells || 2u * (g->cell_count + 1) > g->cell_capacity) {
            g->capped = 1;
            break;
        }
        if (reserve_lines(g, 3) != 0)
            return -1;
        g->cell_count++;
        float o[3] = {(float)(ijk[0] * cell), (float)(ijk[1] * cell), (float)(ijk[2] * cell)};
        for (int a = 0; a < 3; a++) {
            lava_diag_line *l = &g->lines[g->line_count++];
            memcpy(l->a, o, sizeof o);
            memcpy(l->b, o, sizeof o);
            l->b[a] = (float)((ijk[a] + 1) * cell);
            memcpy(l->rgb, rgb, sizeof rgb);
        }
    next:;
    }
    return 0;
}

void lava_grid_view_free(lava_grid_view *g)
{
    free(g->lines);
    free(g->cells);
    memset(g, 0, sizeof *g);
}
