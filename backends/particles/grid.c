/* Particle backend: the uniform cell list (setup over a box, counting-sort rebuild).
   Used by the physics pair search, the blob splitter and the diagnostic bond lines. */
#include "grid.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int lava_pt_grid_setup(lava_pt_grid *g, const double lo[3], const double hi[3], double min_cell,
                     uint32_t max_cells)
{
    double size[3];
    for (int k = 0; k < 3; k++) {
        size[k] = hi[k] - lo[k];
        if (!(size[k] > 1e-6))
            size[k] = 1e-6;
    }
    if (max_cells < 1)
        max_cells = 1;
    double cell = min_cell;
    if (!(cell > 0.0) || !isfinite(cell))
        cell = size[0] + size[1] + size[2];
    /* Smallest cell that keeps the count under the cap: volume / cap, then round up. */
    double floor_cell = cbrt(size[0] * size[1] * size[2] / (double)max_cells);
    if (cell < floor_cell)
        cell = floor_cell;
    uint64_t cells;
    int dim[3];
    for (;;) {
        cells = 1;
        for (int k = 0; k < 3; k++) {
            double d = ceil(size[k] / cell);
            if (d < 1.0)
                d = 1.0;
            if (d > 1e6)
                d = 1e6;
            dim[k] = (int)d;
            cells *= (uint64_t)dim[k];
        }
        if (cells <= max_cells || cells <= 1)
            break;
        cell *= 1.05;
    }
    if (cells > g->cap_cells) {
        uint32_t *start = realloc(g->start, (size_t)(cells + 1) * sizeof *start);
        if (!start)
            return -1;
        g->start = start;
        g->cap_cells = (uint32_t)cells;
    }
    for (int k = 0; k < 3; k++) {
        g->lo[k] = lo[k];
        g->dim[k] = dim[k];
    }
    g->cell = cell;
    g->inv_cell = 1.0 / cell;
    g->cells = (uint32_t)cells;
    memset(g->start, 0, (size_t)(cells + 1) * sizeof *g->start);
    return 0;
}

int lava_pt_grid_reserve(lava_pt_grid *g, uint32_t n)
{
    if (n <= g->cap_n)
        return 0;
    uint32_t *order = realloc(g->order, (size_t)n * sizeof *order);
    if (!order)
        return -1;
    g->order = order;
    uint32_t *cell_of = realloc(g->cell_of, (size_t)n * sizeof *cell_of);
    if (!cell_of)
        return -1;
    g->cell_of = cell_of;
    g->cap_n = n;
    return 0;
}

void lava_pt_grid_build(lava_pt_grid *g, const float *x, const float *y, const float *z, uint32_t n,
                      const uint32_t *pre)
{
    uint32_t *start = g->start;
    memset(start, 0, (size_t)(g->cells + 1) * sizeof *start);
    for (uint32_t i = 0; i < n; i++) {
        uint32_t c = lava_pt_grid_cell(g, x[i], y[i], z[i]);
        g->cell_of[i] = c;
        start[c + 1]++;
    }
    for (uint32_t c = 0; c < g->cells; c++)
        start[c + 1] += start[c];
    /* Scatter with a moving cursor per cell: start[c] walks up to the old start[c + 1]. */
    for (uint32_t k = 0; k < n; k++) {
        uint32_t i = pre ? pre[k] : k;
        g->order[start[g->cell_of[i]]++] = i;
    }
    /* The cursors now sit at each cell's end, which is the next cell's start: shift back. */
    for (uint32_t c = g->cells; c > 0; c--)
        start[c] = start[c - 1];
    start[0] = 0;
}

void lava_pt_grid_free(lava_pt_grid *g)
{
    free(g->start);
    free(g->order);
    free(g->cell_of);
    memset(g, 0, sizeof *g);
}
