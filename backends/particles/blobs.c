/* Particle backend: union-find components under the split distance with a cell list,
   replacing the seed report's O(n^3) transitive closure. Self-contained (tests include it). */
#include "blobs.h"
#include "lavalamp/kit.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

int lava_pt_blobs_reserve(lava_pt_blobs *b, uint32_t n)
{
    if (n < 1)
        n = 1;
    if (lava_pt_grid_reserve(&b->grid, n) != 0)
        return -1;
    if (n <= b->cap)
        return 0;
    uint32_t *p = realloc(b->parent, (size_t)n * sizeof *p);
    if (!p)
        return -1;
    b->parent = p;
    p = realloc(b->by_label, (size_t)n * sizeof *p);
    if (!p)
        return -1;
    b->by_label = p;
    p = realloc(b->count, ((size_t)n + 1) * sizeof *p);
    if (!p)
        return -1;
    b->count = p;
    b->cap = n;
    return 0;
}

void lava_pt_blobs_reset(lava_pt_blobs *b, uint32_t n)
{
    lava_kit_uf_reset(b->parent, n);
}

uint32_t lava_pt_blobs_find(lava_pt_blobs *b, uint32_t i)
{
    return lava_kit_uf_find(b->parent, i);
}

int lava_pt_blobs_union(lava_pt_blobs *b, uint32_t i, uint32_t j)
{
    return lava_kit_uf_unite(b->parent, i, j);
}

static inline double dist2(const float *x, const float *y, const float *z, uint32_t i, uint32_t j)
{
    double dx = (double)x[i] - x[j], dy = (double)y[i] - y[j], dz = (double)z[i] - z[j];
    return dx * dx + dy * dy + dz * dz;
}

/* Bounding box [lo, hi] of the particles (non-finite coordinates are left out of it; an empty
   extent is 0); returns its diagonal squared. */
static double blobs_box(const float *x, const float *y, const float *z, uint32_t n, double lo[3],
                        double hi[3])
{
    for (int k = 0; k < 3; k++) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
    for (uint32_t i = 0; i < n; i++) {
        const double p[3] = {x[i], y[i], z[i]};
        for (int k = 0; k < 3; k++) {
            if (p[k] < lo[k]) lo[k] = p[k];
            if (p[k] > hi[k]) hi[k] = p[k];
        }
    }
    double diag2 = 0.0;
    for (int k = 0; k < 3; k++) {
        if (!(hi[k] >= lo[k])) {
            lo[k] = 0.0;
            hi[k] = 0.0;
        }
        diag2 += (hi[k] - lo[k]) * (hi[k] - lo[k]);
    }
    return diag2;
}

/* Joins pairs between two runs of one label: when both runs are already joined internally
   one hit is enough; otherwise every pair is looked at. */
static void join_runs(lava_pt_blobs *b, const float *x, const float *y, const float *z,
                      const uint32_t *ra, uint32_t na, const uint32_t *rb, uint32_t nb,
                      double d2, int unified)
{
    if (unified) {
        if (lava_pt_blobs_find(b, ra[0]) == lava_pt_blobs_find(b, rb[0]))
            return;
        for (uint32_t p = 0; p < na; p++)
            for (uint32_t q = 0; q < nb; q++)
                if (dist2(x, y, z, ra[p], rb[q]) < d2) {
                    lava_pt_blobs_union(b, ra[p], rb[q]);
                    return;
                }
        return;
    }
    for (uint32_t p = 0; p < na; p++)
        for (uint32_t q = 0; q < nb; q++)
            if (lava_pt_blobs_find(b, ra[p]) != lava_pt_blobs_find(b, rb[q]) &&
                dist2(x, y, z, ra[p], rb[q]) < d2)
                lava_pt_blobs_union(b, ra[p], rb[q]);
}

int lava_pt_blobs_connect(lava_pt_blobs *b, const float *x, const float *y, const float *z,
                        const uint32_t *label, uint32_t n, double d)
{
    if (n < 2 || !(d > 0.0))
        return 0;
    if (lava_pt_blobs_reserve(b, n) != 0)
        return -1;

    double lo[3], hi[3], diag2 = blobs_box(x, y, z, n, lo, hi);

    /* Counting sort by label, so that within each cell one label's particles are a run. */
    uint32_t *count = b->count;
    memset(count, 0, ((size_t)n + 1) * sizeof *count);
    for (uint32_t i = 0; i < n; i++)
        count[(label[i] < n ? label[i] : n - 1) + 1]++;
    for (uint32_t l = 0; l < n; l++)
        count[l + 1] += count[l];
    for (uint32_t i = 0; i < n; i++)
        b->by_label[count[label[i] < n ? label[i] : n - 1]++] = i;

    if (d * d > diag2) {
        /* Every pair is closer than d: each label is one set. */
        for (uint32_t k = 1; k < n; k++)
            if (label[b->by_label[k]] == label[b->by_label[k - 1]])
                lava_pt_blobs_union(b, b->by_label[k - 1], b->by_label[k]);
        return 0;
    }

    double hi_pad[3];
    for (int k = 0; k < 3; k++)
        hi_pad[k] = hi[k] + 1e-6 * (1.0 + fabs(hi[k]));
    /* When d spans many particles, cells of d/2 let a cell's particles be joined wholesale;
       otherwise cells of d (27 neighbours) with pairwise checks are cheaper. */
    uint32_t max_cells = 4u * n + 1024u;
    double volume = 1.0;
    for (int k = 0; k < 3; k++)
        volume *= fmax(hi_pad[k] - lo[k], 1e-6);
    double cell = 0.5 * d >= 2.0 * cbrt(volume / n) ? 0.5 * d : d;
    if (lava_pt_grid_setup(&b->grid, lo, hi_pad, cell, max_cells) != 0)
        return -1;
    lava_pt_grid *g = &b->grid;
    lava_pt_grid_build(g, x, y, z, n, b->by_label);
    int reach = (int)ceil(d * g->inv_cell);
    if (reach < 1)
        reach = 1;
    int unified = g->cell * sqrt(3.0) < d; /* any two points of one cell are closer than d */
    double d2 = d * d;

    for (int cz = 0; cz < g->dim[2]; cz++)
    for (int cy = 0; cy < g->dim[1]; cy++)
    for (int cx = 0; cx < g->dim[0]; cx++) {
        uint32_t c = lava_pt_grid_index(g, cx, cy, cz);
        uint32_t a0 = g->start[c], a1 = g->start[c + 1];
        if (a0 == a1)
            continue;
        const uint32_t *A = g->order;
        /* Within the cell: runs of one label. */
        for (uint32_t r0 = a0; r0 < a1;) {
            uint32_t r1 = r0 + 1;
            while (r1 < a1 && label[A[r1]] == label[A[r0]])
                r1++;
            if (unified) {
                for (uint32_t k = r0 + 1; k < r1; k++)
                    lava_pt_blobs_union(b, A[r0], A[k]);
            } else {
                for (uint32_t p = r0; p < r1; p++)
                    for (uint32_t q = p + 1; q < r1; q++)
                        if (lava_pt_blobs_find(b, A[p]) != lava_pt_blobs_find(b, A[q]) &&
                            dist2(x, y, z, A[p], A[q]) < d2)
                            lava_pt_blobs_union(b, A[p], A[q]);
            }
            r0 = r1;
        }
        /* Neighbour cells in the forward half of the reach cube. */
        for (int dz = 0; dz <= reach; dz++)
        for (int dy = (dz ? -reach : 0); dy <= reach; dy++)
        for (int dx = (dz || dy ? -reach : 1); dx <= reach; dx++) {
            int nx = cx + dx, ny = cy + dy, nz = cz + dz;
            if (nx < 0 || ny < 0 || nx >= g->dim[0] || ny >= g->dim[1] || nz >= g->dim[2])
                continue;
            double gap2 = 0.0;
            int off[3] = {dx, dy, dz};
            for (int k = 0; k < 3; k++) {
                int a = abs(off[k]) - 1;
                if (a > 0)
                    gap2 += (double)a * a * g->cell * g->cell;
            }
            if (gap2 >= d2)
                continue;
            uint32_t nc = lava_pt_grid_index(g, nx, ny, nz);
            uint32_t b0 = g->start[nc], b1 = g->start[nc + 1];
            /* Walk both cells' runs in label order, pairing equal labels. */
            uint32_t p = a0, q = b0;
            while (p < a1 && q < b1) {
                uint32_t lp = label[A[p]], lq = label[A[q]];
                uint32_t p1 = p + 1, q1 = q + 1;
                while (p1 < a1 && label[A[p1]] == lp) p1++;
                while (q1 < b1 && label[A[q1]] == lq) q1++;
                if (lp == lq) {
                    join_runs(b, x, y, z, A + p, p1 - p, A + q, q1 - q, d2, unified);
                    p = p1;
                    q = q1;
                } else if (lp < lq) {
                    p = p1;
                } else {
                    q = q1;
                }
            }
        }
    }
    return 0;
}

uint32_t lava_pt_blobs_components(lava_pt_blobs *b, uint32_t n, uint32_t *comp)
{
    return lava_kit_uf_label(b->parent, n, comp);
}

void lava_pt_blobs_free(lava_pt_blobs *b)
{
    free(b->parent);
    free(b->by_label);
    free(b->count);
    lava_pt_grid_free(&b->grid);
    memset(b, 0, sizeof *b);
}
