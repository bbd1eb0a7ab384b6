/* Particle backend: the Verlet neighbour list (particles re-sorted into cell order, each pair
   within the interaction range plus a skin listed once), rebuilt only when it goes stale. */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Re-sorts the particle arrays into cell order (each cell, and each row of three cells, one
   contiguous run of memory), through the spares: pointer swaps, no copies back. */
static void sort_by_cell(lava_sim *s)
{
    lava_pt_grid *g = &s->grid;
    uint32_t n = s->n;
    lava_pt_grid_build(g, s->x, s->y, s->z, n, NULL);
    const uint32_t *order = g->order;
    float **f[] = {&s->x, &s->y, &s->z, &s->vx, &s->vy, &s->vz, &s->t};
    for (size_t k = 0; k < sizeof f / sizeof f[0]; k++) {
        float *src = *f[k], *dst = s->spare_f;
        for (uint32_t p = 0; p < n; p++)
            dst[p] = src[order[p]];
        s->spare_f = src;
        *f[k] = dst;
    }
    uint32_t *src = s->blob, *dst = s->spare_u;
    for (uint32_t p = 0; p < n; p++)
        dst[p] = src[order[p]];
    s->spare_u = src;
    s->blob = dst;
}

/* Grows the neighbour list (doubling, up to its hard cap). Returns 0, or -1 when it cannot. */
static int grow_neighbours(lava_sim *s)
{
    uint64_t hard = (uint64_t)LAVA_PT_NEIGHBOURS_MAX * s->n + 1024u;
    if (s->nbr_cap >= hard)
        return -1;
    uint64_t cap = s->nbr_cap ? 2 * (uint64_t)s->nbr_cap : 16u * (uint64_t)s->n + 1024u;
    if (cap > hard)
        cap = hard;
    uint32_t *b = realloc(s->nbr, (size_t)cap * sizeof *b);
    if (!b)
        return -1;
    s->nbr = b;
    s->nbr_cap = (uint32_t)cap;
    return 0;
}

/* Pads particle p's entries (from `first`) to a whole number of SIMD blocks with the
   sentinel n, a particle far outside everything's reach: the sweep then never falls back to
   the scalar loop for a remainder. */
static uint32_t pad_entries(uint32_t *list, uint32_t count, uint32_t first, uint32_t n)
{
    while ((count - first) % LAVA_PT_PAD)
        list[count++] = n;
    return count;
}

/* Has anyone moved more than half the skin since the last build (so a pair missing from the
   list may have come within range)? */
static int neighbours_stale(const lava_sim *s)
{
    if (!s->nbr_valid)
        return 1;
    const float lim2 = (float)(0.25 * s->skin * s->skin);
    for (uint32_t i = 0; i < s->n; i++) {
        float dx = s->x[i] - s->x0[i], dy = s->y[i] - s->y0[i], dz = s->z[i] - s->z0[i];
        if (!(dx * dx + dy * dy + dz * dz <= lim2))
            return 1;
    }
    return 0;
}

static void build_neighbours(lava_sim *s);

/* The Verlet neighbour list. Rebuilt (cell sort + one cell-list sweep with the range
   widened by a skin) only when some particle has moved more than half the skin since the last
   build: every 3 to 5 substeps in a busy lamp (blobs rising at cm/s move as a whole). */
void lava_pt_stage_neighbours(lava_sim *s)
{
    if (neighbours_stale(s))
        build_neighbours(s);
}

int lava_pt_fresh_neighbours(lava_sim *s)
{
    if (!neighbours_stale(s))
        return 0;
    build_neighbours(s);
    /* The sort moved the particles: the contact list names them by their old indices. */
    uint32_t *where = s->tmp_a;
    for (uint32_t p = 0; p < s->n; p++)
        where[s->grid.order[p]] = p;
    for (uint32_t k = 0; k < 2 * s->contact_count; k++)
        s->contacts[k] = where[s->contacts[k]];
    return s->nbr_valid ? 0 : -1;
}

/* Appends to list[count...] the particles q in [q0, q1) closer to (xp, yp, zp) than reach
   (squared: reach2), in order, and returns the new count. The caller has room for all of
   them: each candidate is stored and kept only if in reach (no branch on the distance, which
   would mispredict); with SSE four at a time, compacted through a table. */
static uint32_t keep_in_reach(uint32_t *list, uint32_t count, const float *x, const float *y,
                              const float *z, uint32_t q0, uint32_t q1, float xp, float yp,
                              float zp, float reach2)
{
    uint32_t q = q0;
#ifdef LAVA_PT_SSE
    /* Lane numbers of each 4-bit mask's set bits, first set bit first. */
    static const int32_t packed[16][4] = {
        {0, 0, 0, 0}, {0, 0, 0, 0}, {1, 0, 0, 0}, {0, 1, 0, 0}, {2, 0, 0, 0}, {0, 2, 0, 0},
        {1, 2, 0, 0}, {0, 1, 2, 0}, {3, 0, 0, 0}, {0, 3, 0, 0}, {1, 3, 0, 0}, {0, 1, 3, 0},
        {2, 3, 0, 0}, {0, 2, 3, 0}, {1, 2, 3, 0}, {0, 1, 2, 3}};
    static const uint8_t kept[16] = {0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4};
    const __m128 px = _mm_set1_ps(xp), py = _mm_set1_ps(yp), pz = _mm_set1_ps(zp),
                 r2 = _mm_set1_ps(reach2);
    for (; q + 4 <= q1; q += 4) {
        __m128 dx = _mm_sub_ps(_mm_loadu_ps(x + q), px),
               dy = _mm_sub_ps(_mm_loadu_ps(y + q), py),
               dz = _mm_sub_ps(_mm_loadu_ps(z + q), pz);
        /* The same sum, in the same order, as the scalar loop below. */
        __m128 d2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                               _mm_mul_ps(dz, dz));
        int mask = _mm_movemask_ps(_mm_cmplt_ps(d2, r2));
        /* Four entries written, kept[mask] of them counted: the room for every candidate
           covers the ones past the count. */
        _mm_storeu_si128((__m128i *)(list + count),
                         _mm_add_epi32(_mm_set1_epi32((int32_t)q),
                                       _mm_loadu_si128((const __m128i *)packed[mask])));
        count += kept[mask];
    }
#endif
    for (; q < q1; q++) {
        float dx = x[q] - xp, dy = y[q] - yp, dz = z[q] - zp;
        list[count] = q;
        count += dx * dx + dy * dy + dz * dz < reach2;
    }
    return count;
}

static void build_neighbours(lava_sim *s)
{
    uint32_t n = s->n;
    sort_by_cell(s);
    memcpy(s->x0, s->x, n * sizeof *s->x0);
    memcpy(s->y0, s->y, n * sizeof *s->y0);
    memcpy(s->z0, s->z, n * sizeof *s->z0);
    s->nbr_valid = 1;
    s->nbr_builds++;
    double reach = fmax(s->cutoff, s->contact) + s->skin;
    const float reach2 = (float)(reach * reach);
    const lava_pt_grid *g = &s->grid;
    const float *x = s->x, *y = s->y, *z = s->z;
    uint32_t count = 0, cap = s->nbr_cap, *list = s->nbr, *first = s->nbr_start;
    for (int cz = 0; cz < g->dim[2]; cz++)
    for (int cy = 0; cy < g->dim[1]; cy++)
    for (int cx = 0; cx < g->dim[0]; cx++) {
        uint32_t cell = lava_pt_grid_index(g, cx, cy, cz);
        uint32_t a0 = g->start[cell], a1 = g->start[cell + 1];
        if (a0 == a1)
            continue;
        uint32_t r0[6], r1[6];
        int nr = lava_pt_grid_forward_ranges(g, cx, cy, cz, r0 + 1, r1 + 1) + 1;
        for (uint32_t p = a0; p < a1; p++) {
            const float xp = x[p], yp = y[p], zp = z[p];
            first[p] = count;
            r0[0] = p + 1; /* own cell: the particles after p */
            r1[0] = a1;
            uint64_t want = LAVA_PT_PAD - 1; /* room for the padding too */
            for (int k = 0; k < nr; k++)
                want += r1[k] - r0[k];
            while (cap - count < want) {
                s->nbr_count = count;
                if (grow_neighbours(s) != 0)
                    break;
                cap = s->nbr_cap;
                list = s->nbr;
            }
            if (cap - count >= want) {
                for (int k = 0; k < nr; k++)
                    count = keep_in_reach(list, count, x, y, z, r0[k], r1[k], xp, yp, zp,
                                          reach2);
                count = pad_entries(list, count, first[p], n);
                continue;
            }
            for (int k = 0; k < nr; k++)
                for (uint32_t q = r0[k]; q < r1[k]; q++) {
                    float dx = x[q] - xp, dy = y[q] - yp, dz = z[q] - zp;
                    if (dx * dx + dy * dy + dz * dz >= reach2)
                        continue;
                    if (count == cap) {
                        s->nbr_count = count;
                        if (grow_neighbours(s) != 0) {
                            s->nbr_valid = 0; /* too dense to list: sweep cells this substep */
                            return;
                        }
                        cap = s->nbr_cap;
                        list = s->nbr;
                    }
                    list[count++] = q;
                }
            if (cap - count < LAVA_PT_PAD - 1) {
                s->nbr_count = count;
                if (grow_neighbours(s) != 0) {
                    s->nbr_valid = 0;
                    return;
                }
                cap = s->nbr_cap;
                list = s->nbr;
            }
            count = pad_entries(list, count, first[p], n);
        }
    }
    s->nbr_count = count;
    first[n] = count;
}
