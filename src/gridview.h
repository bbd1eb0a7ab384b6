/* The G key's view of the surface grid: every cell the wax surface passes through, drawn as
   wire lines, so the user sees the cell size the extractor worked at (S and X change it). */
#ifndef LAVA_GRIDVIEW_H
#define LAVA_GRIDVIEW_H

#include <stdint.h>
#include "scene.h"

typedef struct lava_grid_view {
    lava_diag_line *lines;          /* the backend's lines first, then the grid's */
    uint32_t line_count, line_capacity;
    uint64_t *cells;                /* open-addressing set of the cells already drawn */
    uint32_t cell_capacity;
    uint32_t cell_count;            /* cells drawn this frame */
    int capped;                     /* 1 if max_cells stopped this frame's grid */
} lava_grid_view;

/* Rebuilds g->lines: first the `extra` lines (the backend's diagnostics), then, for each cell
   of edge `cell` (cm, lattice corners at whole multiples of it, as the surface's) holding a
   centroid of the triangles of `wax` from index `first_index` on, that cell's three edges
   from its lowest corner (its neighbours draw the rest). At most max_cells cells. Returns 0,
   or -1 out of memory (g then holds what fitted). */
int lava_grid_view_build(lava_grid_view *g, const lava_geometry *wax, uint32_t first_index,
                         double cell, const lava_diag_line *extra, uint32_t extra_count,
                         uint32_t max_cells);

void lava_grid_view_free(lava_grid_view *g);

#endif
