/* Particle backend: a uniform cell list over a fixed box (the bottle's bounding box), rebuilt
   by counting sort in O(n + cells), so neighbour searches cost O(n) instead of O(n^2). */
#ifndef LAVA_PT_GRID_H
#define LAVA_PT_GRID_H

#include <stdint.h>

typedef struct lava_pt_grid {
    double lo[3];           /* lower corner of the box, cm */
    double cell, inv_cell;  /* cell edge, cm */
    int dim[3];             /* cells along x, y, z */
    uint32_t cells;         /* dim[0] * dim[1] * dim[2] */
    uint32_t *start;        /* cells + 1 offsets into order */
    uint32_t *order;        /* particle indices, cell by cell */
    uint32_t *cell_of;      /* cell of each particle */
    uint32_t cap_cells, cap_n;
} lava_pt_grid;

/* Lays the grid over the box [lo, hi] with cells of at least min_cell (cm), growing the
   cells until there are at most max_cells of them. Keeps its buffers when they are big enough.
   Returns 0, or -1 if out of memory (the grid is then unusable until a later success). */
int lava_pt_grid_setup(lava_pt_grid *g, const double lo[3], const double hi[3], double min_cell,
                     uint32_t max_cells);

/* Reserves room for n particles. Returns 0 or -1. */
int lava_pt_grid_reserve(lava_pt_grid *g, uint32_t n);

/* Index of the cell at (cx, cy, cz), each inside the grid's dimensions. */
static inline uint32_t lava_pt_grid_index(const lava_pt_grid *g, int cx, int cy, int cz)
{
    return (uint32_t)cx + (uint32_t)g->dim[0] * ((uint32_t)cy + (uint32_t)g->dim[1] * (uint32_t)cz);
}

/* Cell index of a point (points outside the box, or not finite, go to the nearest cell). */
static inline uint32_t lava_pt_grid_cell(const lava_pt_grid *g, double x, double y, double z)
{
    double p[3] = {x, y, z};
    int c[3];
    for (int k = 0; k < 3; k++) {
        double f = (p[k] - g->lo[k]) * g->inv_cell;
        if (!(f > 0.0))
            f = 0.0; /* also NaN */
        if (f > (double)(g->dim[k] - 1))
            f = (double)(g->dim[k] - 1);
        c[k] = (int)f;
    }
    return (uint32_t)c[0] + (uint32_t)g->dim[0] * ((uint32_t)c[1] + (uint32_t)g->dim[1] * (uint32_t)c[2]);
}

/* The contiguous neighbour ranges of a cell that make each pair appear once: its +x neighbour
   (if inside the row) and the three-cell rows at (dy, dz) = (1, 0), (-1..1, 1) -- 13 of the 26
   neighbours. Returns how many ranges it wrote into r0/r1 (at most 5). */
static inline int lava_pt_grid_forward_ranges(const lava_pt_grid *g, int cx, int cy, int cz,
                                              uint32_t r0[5], uint32_t r1[5])
{
    static const int rows[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}}; /* (dy, dz) */
    const int nxc = g->dim[0], nyc = g->dim[1], nzc = g->dim[2];
    uint32_t cell = (uint32_t)cx + (uint32_t)nxc * ((uint32_t)cy + (uint32_t)nyc * (uint32_t)cz);
    int nr = 0;
    if (cx + 1 < nxc) {
        r0[nr] = g->start[cell + 1];
        r1[nr++] = g->start[cell + 2];
    }
    for (int k = 0; k < 4; k++) {
        int ny = cy + rows[k][0], nz = cz + rows[k][1];
        if (ny < 0 || ny >= nyc || nz >= nzc)
            continue;
        uint32_t row = (uint32_t)nxc * ((uint32_t)ny + (uint32_t)nyc * (uint32_t)nz);
        int lo = cx > 0 ? cx - 1 : 0, hi = cx + 1 < nxc ? cx + 1 : nxc - 1;
        r0[nr] = g->start[row + (uint32_t)lo];
        r1[nr++] = g->start[row + (uint32_t)hi + 1];
    }
    return nr;
}

/* Sorts n particles into cells. If pre is not NULL the particles are taken in that order
   (a permutation of 0..n-1), and each cell keeps it; else in index order. */
void lava_pt_grid_build(lava_pt_grid *g, const float *x, const float *y, const float *z, uint32_t n,
                      const uint32_t *pre);

/* Frees the buffers (the struct may be reused after lava_pt_grid_setup). */
void lava_pt_grid_free(lava_pt_grid *g);

#endif
