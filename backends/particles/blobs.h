/* Particle backend: blobs as connected components. Union-find over the pairs of same-blob
   particles closer than the split distance, found with a cell list: linear in the particles. */
#ifndef LAVA_PT_BLOBS_H
#define LAVA_PT_BLOBS_H

#include <stdint.h>
#include "grid.h"

typedef struct lava_pt_blobs {
    uint32_t *parent;     /* union-find forest; a root is the smallest index of its set */
    uint32_t *by_label;   /* scratch: particles sorted by label */
    uint32_t *count;      /* scratch: label histogram */
    uint32_t cap;
    lava_pt_grid grid;      /* cell list sized to the split distance */
} lava_pt_blobs;

/* Makes room for n particles. Returns 0, or -1 if out of memory. */
int lava_pt_blobs_reserve(lava_pt_blobs *b, uint32_t n);

/* Puts each of the n particles in a set of its own. */
void lava_pt_blobs_reset(lava_pt_blobs *b, uint32_t n);

/* Root of i's set (with path halving). */
uint32_t lava_pt_blobs_find(lava_pt_blobs *b, uint32_t i);

/* Joins the sets of i and j. Returns 1 if they were apart, 0 if already joined. */
int lava_pt_blobs_union(lava_pt_blobs *b, uint32_t i, uint32_t j);

/* Joins every pair of particles that have the same label and lie closer than d (cm).
   Labels must be < n. Cost O(n) for d up to a few particle spacings (a cell list with cells
   of d/2 whose particles are joined wholesale); when d exceeds the particles' bounding box
   every label becomes one set at once. Returns 0, or -1 if out of memory. */
int lava_pt_blobs_connect(lava_pt_blobs *b, const float *x, const float *y, const float *z,
                        const uint32_t *label, uint32_t n, double d);

/* Writes each particle's component, numbered 0, 1, ... in order of each component's smallest
   particle index (so the numbering is deterministic), and returns the number of components. */
uint32_t lava_pt_blobs_components(lava_pt_blobs *b, uint32_t n, uint32_t *comp);

/* Frees the buffers. */
void lava_pt_blobs_free(lava_pt_blobs *b);

#endif
