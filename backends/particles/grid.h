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

/* Sorts n particles into cells. If pre is not NULL the particles are taken in that order
   (a permutation of 0..n-1), and each cell keeps it; else in index order. */
void lava_pt_grid_build(lava_pt_grid *g, const float *x, const float *y, const float *z, uint32_t n,
                      const uint32_t *pre);

/* Frees the buffers (the struct may be reused after lava_pt_grid_setup). */
void lava_pt_grid_free(lava_pt_grid *g);

#endif
