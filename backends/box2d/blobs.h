/* box2d backend: the pure logic its C++ files share with tests/test_box2d.c (the bond-break
   rule, blobs as union-find components, blob ids across splits and merges). */
#ifndef LAVA_B2_BLOBS_H
#define LAVA_B2_BLOBS_H

/* Written in the common subset of C11 and C++17, static inline only, so the test compiles the
   very code the backend runs without the plugin exporting anything but its descriptor. */
#include <stdint.h>
#include <string.h>

#include "lavalamp/kit.h"

/* Support radius of a reported ball / body radius: large enough that the surface the core
   draws around a blob's balls is smooth rather than beaded (tests use it to tell touching). */
#define LAVA_B2_BALL_SUPPORT 3.5

/* ---- Bonds ------------------------------------------------------------------------------- */

/* A bond breaks once stretched past `split` rest lengths (or when its length is not a number:
   a broken body must not hold its blob together). */
static inline int lava_b2_bond_breaks(double length, double rest, double split)
{
    return !(length <= split * rest);
}

/* ---- Union-find (the kit's, lavalamp/kit.h) ----------------------------------------------- */

/* Components of n nodes joined by `count` pairs (pairs[2k], pairs[2k + 1]); pairs naming a
   node >= n are ignored. parent: n entries of scratch. Returns the number of components. */
static inline uint32_t lava_b2_components(uint32_t n, const uint32_t *pairs, uint32_t count,
                                          uint32_t *parent, uint32_t *comp)
{
    lava_kit_uf_reset(parent, n);
    for (uint32_t k = 0; k < count; k++)
        if (pairs[2 * k] < n && pairs[2 * k + 1] < n)
            lava_kit_uf_unite(parent, pairs[2 * k], pairs[2 * k + 1]);
    return lava_kit_uf_label(parent, n, comp);
}

/* ---- Blob ids across a pass ---------------------------------------------------------------- */

/* Scratch for lava_b2_relabel, for up to n nodes: 8 * n + 1 uint32 in one block. */
typedef struct lava_b2_relabel_scratch {
    uint32_t *order, *tmp;      /* n each: nodes sorted by (component, old blob) */
    uint32_t *count;            /* n + 1: counting-sort histogram */
    uint32_t *heir, *heir_size; /* n each, per old blob: its largest piece, that piece's size */
    uint32_t *best, *best_size; /* n each, per component: its largest old blob piece */
    uint32_t *pieces;           /* n, per old blob: how many components it went to */
} lava_b2_relabel_scratch;

/* Points the scratch arrays into `block` (8 * n + 1 uint32). */
static inline void lava_b2_relabel_bind(lava_b2_relabel_scratch *s, uint32_t *block, uint32_t n)
{
    s->order = block;
    s->tmp = block + n;
    s->count = block + 2 * (size_t)n;
    s->heir = block + 3 * (size_t)n + 1;
    s->heir_size = block + 4 * (size_t)n + 1;
    s->best = block + 5 * (size_t)n + 1;
    s->best_size = block + 6 * (size_t)n + 1;
    s->pieces = block + 7 * (size_t)n + 1;
}

/* One blob pass's bookkeeping. Node i was in old blob old_blob[i] (< old_count, id
   old_id[...]) and is now in component comp[i] (< comp_count). Fills new_id[c] for every
   component: of the old blobs whose largest piece it is (ties: the lower component), it keeps
   the id of the one it holds most of (ties: the lower blob); a component that is no blob's
   largest piece gets *next_id (then incremented).
   Adds to *splits one per extra piece an old blob broke into and to *merges one per extra old
   blob a component joined. Assumes n, old_count and comp_count fit the scratch. */
static inline void lava_b2_relabel(uint32_t n, const uint32_t *old_blob, const uint32_t *old_id,
                                   uint32_t old_count, const uint32_t *comp, uint32_t comp_count,
                                   uint32_t *new_id, uint32_t *next_id, uint64_t *splits,
                                   uint64_t *merges, lava_b2_relabel_scratch *s)
{
    /* Counting sort by old blob, then stably by component: runs of (component, old blob). */
    memset(s->count, 0, ((size_t)old_count + 1) * sizeof *s->count);
    for (uint32_t i = 0; i < n; i++)
        s->count[old_blob[i] + 1]++;
    for (uint32_t b = 0; b < old_count; b++)
        s->count[b + 1] += s->count[b];
    for (uint32_t i = 0; i < n; i++)
        s->tmp[s->count[old_blob[i]]++] = i;
    memset(s->count, 0, ((size_t)comp_count + 1) * sizeof *s->count);
    for (uint32_t i = 0; i < n; i++)
        s->count[comp[i] + 1]++;
    for (uint32_t c = 0; c < comp_count; c++)
        s->count[c + 1] += s->count[c];
    for (uint32_t k = 0; k < n; k++)
        s->order[s->count[comp[s->tmp[k]]]++] = s->tmp[k];

    for (uint32_t b = 0; b < old_count; b++)
        s->heir_size[b] = s->pieces[b] = 0;
    /* First over the runs: each old blob's largest piece (its heir) and how many pieces. */
    for (uint32_t k = 0; k < n;) {
        uint32_t c = comp[s->order[k]], b = old_blob[s->order[k]], size = 0;
        while (k < n && comp[s->order[k]] == c && old_blob[s->order[k]] == b) {
            size++;
            k++;
        }
        /* Runs come in increasing (c, b): a strict > keeps the lower index on ties. */
        if (size > s->heir_size[b]) {
            s->heir_size[b] = size;
            s->heir[b] = c;
        }
        if (s->pieces[b]++ > 0)
            (*splits)++;
    }
    /* Then per component: how many old blobs it joined, and the largest of those whose heir
       it is (the id it inherits). */
    for (uint32_t c = 0; c < comp_count; c++)
        s->best_size[c] = 0;
    for (uint32_t k = 0; k < n;) {
        uint32_t c = comp[s->order[k]], blobs = 0;
        while (k < n && comp[s->order[k]] == c) {
            uint32_t b = old_blob[s->order[k]], size = 0;
            while (k < n && comp[s->order[k]] == c && old_blob[s->order[k]] == b) {
                size++;
                k++;
            }
            blobs++;
            if (s->heir[b] == c && size > s->best_size[c]) {
                s->best_size[c] = size;
                s->best[c] = b;
            }
        }
        *merges += blobs - 1;
    }
    for (uint32_t c = 0; c < comp_count; c++)
        new_id[c] = s->best_size[c] > 0 ? old_id[s->best[c]] : (*next_id)++;
}

#endif
