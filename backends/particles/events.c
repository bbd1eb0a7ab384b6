/* Particle backend: the blob pass. Turns components into blobs with stable ids, counts
   splits, merges and blob-blob collisions, and repairs what must never happen. */
#include "sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>


static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

/* Repairs what must never happen (non-finite values, wax outside the glass), counting it. */
static void check_particles(lava_sim *s)
{
    const lava_bottle *b = &s->lamp.bottle;
    for (uint32_t i = 0; i < s->n; i++) {
        if (!isfinite(s->t[i])) {
            s->non_finite_found++;
            s->t[i] = 0.0f;
        }
        if (lava_pt_clear_of_glass(s, i))
            continue; /* inside, finite: nothing to count or repair */
        double x = s->x[i], y = s->y[i], z = s->z[i];
        if (isfinite(x) && isfinite(y) && isfinite(z)) {
            double r = lava_bottle_radius(b, y);
            if (y < 0.0 || y > b->height || x * x + z * z > r * r)
                s->outside_found++;
        }
        lava_pt_contain(s, i); /* counts and repairs non-finite positions */
    }
}

/* Counts blob pairs that started touching: pairs are remembered by id (so relabelling does
   not make an old contact look new) for LAVA_KIT_RECONTACT seconds after they last touched, so a
   resting contact that flickers counts once. */
static void count_collisions(lava_sim *s, int count_events)
{
    uint32_t m = 0;
    for (uint32_t k = 0; k < s->pair_count; k++) {
        uint32_t slot = s->pair_list[k];
        uint64_t key = s->pair_table[slot];
        s->pair_table[slot] = 0;
        uint32_t a = (uint32_t)(key >> 32) - 1, b = (uint32_t)key - 1;
        if (a >= s->blob_count || b >= s->blob_count)
            continue;
        uint32_t ia = s->blob_id[a], ib = s->blob_id[b];
        if (ia > ib) {
            uint32_t t = ia;
            ia = ib;
            ib = t;
        }
        s->cur_pairs[m++] = ((uint64_t)ia << 32) | ib;
    }
    s->pair_count = 0;
    qsort(s->cur_pairs, m, sizeof *s->cur_pairs, cmp_u64);
    uint32_t u = 0;
    for (uint32_t k = 0; k < m; k++)
        if (u == 0 || s->cur_pairs[k] != s->cur_pairs[u - 1])
            s->cur_pairs[u++] = s->cur_pairs[k];
    /* Merge the remembered pairs (prev, sorted) with this pass's into mem, then swap. */
    uint64_t fresh = 0;
    uint32_t out = lava_kit_contacts_merge(s->prev_pairs, s->prev_time, s->prev_pair_count,
                                           s->cur_pairs, u, s->sim_time, s->mem_pairs,
                                           s->mem_time, LAVA_PT_CONTACT_SET, &fresh);
    if (count_events)
        s->collisions += fresh;
    uint64_t *t = s->prev_pairs;
    s->prev_pairs = s->mem_pairs;
    s->mem_pairs = t;
    double *tt = s->prev_time;
    s->prev_time = s->mem_time;
    s->mem_time = tt;
    s->prev_pair_count = out;
}

/* Joins same-blob pairs closer than D straight from the physics neighbour list, when it
   can hold every such pair: D within the interaction range. A stale list is rebuilt first
   (the next substep would rebuild it anyway), which is far cheaper than a search of its own.
   Returns 1 if it did, 0 if the cell-list search must do it. */
static int list_connect(lava_sim *s)
{
    if (!(s->split <= fmax(s->cutoff, s->contact)) || lava_pt_fresh_neighbours(s) != 0)
        return 0;
    const float d2 = (float)(s->split * s->split);
    for (uint32_t i = 0; i < s->n; i++)
        for (uint32_t k = s->nbr_start[i]; k < s->nbr_start[i + 1]; k++) {
            uint32_t j = s->nbr[k];
            if (j >= s->n || s->blob[i] != s->blob[j]) /* j = n: padding */
                continue;
            float dx = s->x[j] - s->x[i], dy = s->y[j] - s->y[i], dz = s->z[j] - s->z[i];
            if (dx * dx + dy * dy + dz * dz < d2)
                lava_pt_blobs_union(&s->uf, i, j);
        }
    return 1;
}

int lava_pt_blob_pass(lava_sim *s, int count_events)
{
    const uint32_t n = s->n;
    if (s->blob_count == 0) {
        /* Never labelled: everything starts as one blob. */
        for (uint32_t i = 0; i < n; i++)
            s->blob[i] = 0;
        s->blob_id[0] = s->next_blob_id++;
        s->blob_grounded[0] = 1;
        s->blob_count = 1;
    }
    const uint32_t old_count = s->blob_count;
    check_particles(s);
    count_collisions(s, count_events);

    /* Components: same-blob pairs closer than D, plus hot contacts with the pool. */
    lava_pt_blobs_reset(&s->uf, n);
    if (!list_connect(s) &&
        lava_pt_blobs_connect(&s->uf, s->x, s->y, s->z, s->blob, n, s->split) != 0)
        return -1;
    /* Merges: a blob that has settled on the pool (not rising away from it, as one that has
       just split off is) joins it where they touch, once both sides are warm. */
    for (uint32_t b = 0; b < old_count; b++)
        s->blob_vy[b] = 0.0f;
    for (uint32_t i = 0; i < n; i++)
        s->blob_vy[s->blob[i]] += s->vy[i];
    for (uint32_t b = 0; b < old_count; b++)
        s->blob_vy[b] /= (float)(s->blob_size[b] ? s->blob_size[b] : 1);
    for (uint32_t k = 0; k < s->contact_count; k++) {
        uint32_t i = s->contacts[2 * k], j = s->contacts[2 * k + 1];
        uint32_t bi = s->blob[i], bj = s->blob[j];
        if (s->t[i] < LAVA_PT_MERGE_T || s->t[j] < LAVA_PT_MERGE_T)
            continue;
        if ((s->blob_grounded[bi] && s->blob_vy[bj] <= LAVA_KIT_SETTLED_SPEED) ||
            (s->blob_grounded[bj] && s->blob_vy[bi] <= LAVA_KIT_SETTLED_SPEED))
            lava_pt_blobs_union(&s->uf, i, j);
    }
    uint32_t *comp = s->comp;
    uint32_t count = lava_pt_blobs_components(&s->uf, n, comp);

    /* Particles by component (counting sort). */
    uint32_t *start = s->tmp_a, *order = s->tmp_b;
    memset(start, 0, ((size_t)count + 1) * sizeof *start);
    for (uint32_t i = 0; i < n; i++)
        start[comp[i] + 1]++;
    for (uint32_t c = 0; c < count; c++)
        start[c + 1] += start[c];
    for (uint32_t i = 0; i < n; i++)
        order[start[comp[i]]++] = i;
    for (uint32_t c = count; c > 0; c--)
        start[c] = start[c - 1];
    start[0] = 0;

    /* Per old blob: stamp (last component seen in), its count there, and the number of
       components it went to. Per component: its dominant old blob and that blob's share. */
    uint32_t *stamp = s->tmp_c, *share = s->tmp_c + n, *spread = s->tmp_d;
    uint32_t *best = s->tmp_d + n, *dom = s->tmp_a + n + 1, *dom_count = s->tmp_b + n;
    for (uint32_t b = 0; b < old_count; b++) {
        stamp[b] = UINT32_MAX;
        spread[b] = 0;
        best[b] = UINT32_MAX;
    }
    uint64_t splits = 0, merges = 0;
    for (uint32_t c = 0; c < count; c++) {
        uint32_t distinct = 0, top = UINT32_MAX, top_count = 0;
        for (uint32_t k = start[c]; k < start[c + 1]; k++) {
            uint32_t b = s->blob[order[k]];
            if (b >= old_count)
                b = 0;
            if (stamp[b] != c) {
                stamp[b] = c;
                share[b] = 0;
                spread[b]++;
                distinct++;
            }
            share[b]++;
            if (share[b] > top_count || (share[b] == top_count && b < top)) {
                top = b;
                top_count = share[b];
            }
        }
        merges += distinct - 1;
        dom[c] = top;
        dom_count[c] = top_count;
    }
    for (uint32_t b = 0; b < old_count; b++)
        if (spread[b] > 1)
            splits += spread[b] - 1;
    /* The component holding most of an old blob keeps its id; the others get new ones. */
    for (uint32_t c = 0; c < count; c++) {
        uint32_t b = dom[c];
        if (best[b] == UINT32_MAX || dom_count[c] > dom_count[best[b]])
            best[b] = c;
    }
    uint32_t *new_id = s->tmp_d + 2 * n;
    for (uint32_t c = 0; c < count; c++)
        new_id[c] = (old_count && best[dom[c]] == c) ? s->blob_id[dom[c]] : s->next_blob_id++;
    if (count_events) {
        s->splits += splits;
        s->merges += merges;
    }

    /* How long each blob has been free: a blob that keeps its id and was free goes on
       counting; one just split off or merged starts at 0 (tension.c eases its pull in). */
    float *age = s->blob_age_spare;
    for (uint32_t c = 0; c < count; c++) {
        uint32_t b = dom[c];
        int kept = old_count && best[b] == c && b < old_count;
        age[c] = kept && !s->blob_grounded[b] && s->blob_size[b] == dom_count[c] &&
                         start[c + 1] - start[c] == dom_count[c]
                     ? s->blob_age[b] + (float)LAVA_PT_BLOB_INTERVAL
                     : 0.0f;
    }
    s->blob_age_spare = s->blob_age;
    s->blob_age = age;

    /* Relabel. */
    s->blob_count = count;
    for (uint32_t c = 0; c < count; c++) {
        s->blob_id[c] = new_id[c];
        s->blob_size[c] = start[c + 1] - start[c];
        s->blob_grounded[c] = 0;
    }
    double ground = s->radius + 0.25 * s->spacing;
    for (uint32_t i = 0; i < n; i++) {
        s->blob[i] = comp[i];
        if (s->y[i] < ground)
            s->blob_grounded[comp[i]] = 1;
    }
    for (uint32_t c = 0; c < count; c++)
        if (s->blob_grounded[c])
            s->blob_age[c] = 0.0f;
    return 0;
}
