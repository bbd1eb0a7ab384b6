/* The surface extractor's merges and splits across calls (options.blend_time): blobs matched
   by blob_id and position, and the bridge groups that grow or pinch off the neck between them. */
#include "surface_internal.h"

/* Grid key of the cell holding (u, v, w) in cell units. */
static inline uint64_t surf_key_of(float u, float v, float w)
{
    int i = (int)floorf(u), j = (int)floorf(v), k = (int)floorf(w);
    return (uint64_t)(uint32_t)(i + LATTICE_HALF) | ((uint64_t)(uint32_t)(j + LATTICE_HALF) << 20) |
           ((uint64_t)(uint32_t)(k + LATTICE_HALF) << 40);
}

/* ---- Gradual merges and splits across calls (options.blend_time) --------------------------- */

/* Uniform-grid lookup of the nearest ball within `tol`: cells of tol, chained through next[]. */
static int surf_grid_build(lava_surface *s, const surf_flat *f, uint32_t n, float tol)
{
    void *p = s->grid_next;
    if (surf_grow(&p, &s->grid_next_cap, (size_t)n + 1, sizeof(uint32_t)) != 0)
        return -1;
    s->grid_next = p;
    if (++s->grid_gen == 0) {
        if (s->grid.slots)
            memset(s->grid.slots, 0, ((size_t)s->grid.mask + 1) * sizeof *s->grid.slots);
        s->grid_gen = 1;
    }
    s->grid.count = 0;
    s->grid_inv = 1.0f / tol;
    for (uint32_t i = 0; i < n; i++) {
        const lava_ball *b = f[i].ball;
        uint64_t key = surf_key_of(b->x * s->grid_inv, b->y * s->grid_inv, b->z * s->grid_inv);
        if (surf_table_reserve(&s->grid, s->grid_gen) != 0)
            return -1;
        int found;
        surf_slot *sl = surf_table_find(&s->grid, s->grid_gen, key, &found);
        if (found) {
            s->grid_next[i] = sl->val;
            sl->val = i;
        } else {
            s->grid_next[i] = UINT32_MAX;
            surf_table_claim(&s->grid, sl, s->grid_gen, key, i);
        }
    }
    return 0;
}

/* The nearest ball of f within tol of b (of group `only` unless it is UINT32_MAX, and not
   taken), or UINT32_MAX. */
static uint32_t surf_grid_nearest(const lava_surface *s, const surf_flat *f, const lava_ball *b,
                                  float tol, uint32_t only, const uint8_t *taken)
{
    float u[3] = {b->x * s->grid_inv, b->y * s->grid_inv, b->z * s->grid_inv};
    uint32_t best = UINT32_MAX;
    float best_d2 = tol * tol;
    for (int dz = -1; dz <= 1; dz++)
        for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                uint64_t key = surf_key_of(u[0] + (float)dx, u[1] + (float)dy, u[2] + (float)dz);
                int found;
                const surf_slot *sl = surf_table_find(&s->grid, s->grid_gen, key, &found);
                for (uint32_t i = found ? sl->val : UINT32_MAX; i != UINT32_MAX;
                     i = s->grid_next[i]) {
                    if ((only != UINT32_MAX && f[i].group != only) || (taken && taken[i]))
                        continue;
                    float ex = f[i].ball->x - b->x, ey = f[i].ball->y - b->y,
                          ez = f[i].ball->z - b->z, d2 = ex * ex + ey * ey + ez * ez;
                    if (d2 <= best_d2) {
                        best_d2 = d2;
                        best = i;
                    }
                }
            }
    return best;
}

static int surf_cmp_id(const void *a, const void *b)
{
    const uint32_t *x = a, *y = b;
    return x[0] < y[0] ? -1 : x[0] > y[0] ? 1 : (x[1] > y[1]) - (x[1] < y[1]);
}

/* Group index with blob id `id` in a sorted (id, index) list, or UINT32_MAX. */
static uint32_t surf_find_id(const uint32_t *pairs, uint32_t n, uint32_t id)
{
    uint32_t lo = 0, hi = n;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (pairs[2 * mid] < id)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < n && pairs[2 * lo] == id ? pairs[2 * lo + 1] : UINT32_MAX;
}

/* Sorted (id, index) pairs of the groups' blob ids; -1 when out of memory. */
static int surf_sort_ids(uint32_t **pairs, size_t *cap, const uint32_t *ids, uint32_t n)
{
    void *p = *pairs;
    if (surf_grow(&p, cap, 2 * (size_t)n + 2, sizeof(uint32_t)) != 0)
        return -1;
    *pairs = p;
    for (uint32_t g = 0; g < n; g++) {
        (*pairs)[2 * g] = ids[g];
        (*pairs)[2 * g + 1] = g;
    }
    qsort(*pairs, n, 2 * sizeof(uint32_t), surf_cmp_id);
    return 0;
}

/* Flattens the usable balls of groups (count > 0) into s->flat; the largest radius. */
static int surf_flatten(lava_surface *s, const lava_metaball_group *g, uint32_t count,
                        uint32_t *n, float *rmax)
{
    size_t total = 0;
    for (uint32_t i = 0; i < count; i++)
        total += g[i].balls ? g[i].ball_count : 0;
    void *p = s->flat;
    if (total > UINT32_MAX - 1 || surf_grow(&p, &s->flat_cap, total + 1, sizeof *s->flat) != 0)
        return -1;
    s->flat = p;
    uint32_t k = 0;
    *rmax = 0.0f;
    for (uint32_t i = 0; i < count; i++)
        for (uint32_t j = 0; g[i].balls && j < g[i].ball_count; j++)
            if (surf_ball_ok(&g[i].balls[j])) {
                s->flat[k].ball = &g[i].balls[j];
                s->flat[k++].group = i;
                *rmax = g[i].balls[j].radius > *rmax ? g[i].balls[j].radius : *rmax;
            }
    *n = k;
    return 0;
}

void lava_surface_fade_drop(lava_surface *s, uint32_t i)
{
    free(s->fade[i].part);
    s->fade[i] = s->fade[--s->fade_count];
}

/* The group `id` of the previous call (or of this one, `now`) that most of `probe`'s sampled
   balls lie on, by the grid built over `f`; UINT32_MAX if none. */
static uint32_t surf_where(const lava_surface *s, const surf_flat *f, const lava_ball *probe,
                           uint32_t n, float tol)
{
    uint32_t votes[SURF_MATCH_PROBE], hits = 0;
    for (uint32_t k = 0; k < SURF_MATCH_PROBE && k < n; k++) {
        uint32_t i = surf_grid_nearest(s, f, &probe[(uint64_t)k * n / SURF_MATCH_PROBE], tol,
                                       UINT32_MAX, NULL);
        if (i != UINT32_MAX)
            votes[hits++] = f[i].group;
    }
    uint32_t best = UINT32_MAX, best_n = 0;
    for (uint32_t a = 0; a < hits; a++) {
        uint32_t c = 0;
        for (uint32_t b = 0; b < hits; b++)
            c += votes[b] == votes[a];
        if (c > best_n || (c == best_n && votes[a] < best)) {
            best_n = c;
            best = votes[a];
        }
    }
    return 2 * best_n > hits ? best : UINT32_MAX;
}

/* Appends balls to the mix; returns their first index there, or -1 when out of memory. */
static int64_t surf_mix_reserve(lava_surface *s, size_t n)
{
    void *p = s->mix_balls;
    if (surf_grow(&p, &s->mix_ball_cap, s->mix_ball_count + n + 1, sizeof *s->mix_balls) != 0)
        return -1;
    s->mix_balls = p;
    size_t at = s->mix_ball_count;
    s->mix_ball_count += n;
    return (int64_t)at;
}

/* One group of the mix: balls [at, at + n) of mix_balls (or `direct`), weight w. Pointers into
   mix_balls are set once all are appended (it may move). */
static int surf_mix_group(lava_surface *s, const lava_ball *direct, size_t at, uint32_t n,
                          uint32_t id, float w)
{
    void *p = s->mix_groups;
    size_t cap = s->mix_cap;
    if (surf_grow(&p, &cap, (size_t)s->mix_count + 1, sizeof *s->mix_groups) != 0)
        return -1;
    s->mix_groups = p;
    p = s->mix_weights;
    if (surf_grow(&p, &s->mix_cap, (size_t)s->mix_count + 1, sizeof *s->mix_weights) != 0)
        return -1;
    s->mix_weights = p;
    p = s->mix_at;
    size_t cap2 = s->mix_at_cap;
    if (surf_grow(&p, &cap2, (size_t)s->mix_count + 1, sizeof *s->mix_at) != 0)
        return -1;
    s->mix_at = p;
    s->mix_at_cap = cap2;
    lava_metaball_group *g = &s->mix_groups[s->mix_count];
    g->balls = direct;
    g->ball_count = n;
    g->blob_id = id;
    p = s->mix_partner;
    if (surf_grow(&p, &s->mix_partner_cap, (size_t)s->mix_count + 1, sizeof *s->mix_partner) != 0)
        return -1;
    s->mix_partner = p;
    s->mix_partner[s->mix_count] = UINT32_MAX;
    s->mix_at[s->mix_count] = direct ? SIZE_MAX : at;
    s->mix_weights[s->mix_count++] = w;
    return 0;
}

/* Sorts this call's blob ids (and the last call's) for surf_find_id. */
static int surf_blend_ids(lava_surface *s, const lava_metaball_group *groups, uint32_t count)
{
    void *p = s->cur_ids;
    if (surf_grow(&p, &s->cur_ids_cap, (size_t)count + 1, sizeof(uint32_t)) != 0)
        return -1;
    s->cur_ids = p;
    for (uint32_t g = 0; g < count; g++)
        s->cur_ids[g] = groups[g].blob_id;
    if (surf_sort_ids(&s->cur_sorted, &s->cur_sorted_cap, s->cur_ids, count) != 0 ||
        (s->have_prev &&
         surf_sort_ids(&s->prev_sorted, &s->prev_sorted_cap, s->prev_id, s->prev_count) != 0))
        return -1;
    return 0;
}

/* Starts the fades this call shows: splits (a new id whose balls lay on a group that goes on)
   and merges (an id gone whose balls lie on a group that was there before); leaves the grid
   over this call's n balls built. */
static int surf_blend_detect(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                             uint32_t n, float tol, double now)
{
    if (s->have_prev && n > 0) {
        /* Splits: a new id whose balls lay on a group that goes on. */
        int grid_prev = 0;
        for (uint32_t g = 0; g < count && s->fade_count < SURF_MAX_FADES; g++) {
            if (!groups[g].balls || groups[g].ball_count == 0 ||
                surf_find_id(s->prev_sorted, s->prev_count, groups[g].blob_id) != UINT32_MAX)
                continue;
            if (!grid_prev) {
                if (surf_grid_build(s, s->prev_flat, s->prev_ball_count, tol) != 0)
                    return -1;
                grid_prev = 1;
            }
            uint32_t from = surf_where(s, s->prev_flat, groups[g].balls, groups[g].ball_count, tol);
            if (from == UINT32_MAX)
                continue;
            uint32_t big = s->prev_id[from];
            if (big == groups[g].blob_id ||
                surf_find_id(s->cur_sorted, count, big) == UINT32_MAX)
                continue;
            s->fade[s->fade_count++] = (surf_fade){0, big, groups[g].blob_id, now, NULL, 0};
        }
        /* Merges: an id gone whose balls lie on a group that was there before. */
        if (surf_grid_build(s, s->flat, n, tol) != 0)
            return -1;
        for (uint32_t q = 0; q < s->prev_count && s->fade_count < SURF_MAX_FADES; q++) {
            if (s->prev_n[q] == 0 ||
                surf_find_id(s->cur_sorted, count, s->prev_id[q]) != UINT32_MAX)
                continue;
            const lava_ball *pb = &s->prev_balls[s->prev_first[q]];
            uint32_t to = surf_where(s, s->flat, pb, s->prev_n[q], tol);
            if (to == UINT32_MAX ||
                surf_find_id(s->prev_sorted, s->prev_count, groups[to].blob_id) == UINT32_MAX)
                continue;
            lava_ball *part = malloc((size_t)s->prev_n[q] * sizeof *part);
            if (!part)
                return -1;
            memcpy(part, pb, (size_t)s->prev_n[q] * sizeof *part);
            s->fade[s->fade_count++] =
                (surf_fade){1, groups[to].blob_id, s->prev_id[q], now, part, s->prev_n[q]};
        }
    } else if (n > 0 && surf_grid_build(s, s->flat, n, tol) != 0) {
        return -1;
    }
    return 0;
}

/* Follows each merged part into its new group: the nearest free ball there of each of its
   balls of the last call (s->taken[j] = 1 + the fade holding ball j); drops the fades whose
   blobs are gone. */
static int surf_blend_follow(lava_surface *s, uint32_t count, uint32_t n, float tol)
{
    void *p = s->taken;
    if (surf_grow(&p, &s->taken_cap, (size_t)n + 1, 1) != 0)
        return -1;
    s->taken = p;
    memset(s->taken, 0, (size_t)n + 1);
    for (uint32_t i = s->fade_count; i-- > 0;) {
        surf_fade *f = &s->fade[i];
        uint32_t big = surf_find_id(s->cur_sorted, count, f->big);
        uint32_t small = surf_find_id(s->cur_sorted, count, f->small);
        int gone = big == UINT32_MAX || (f->merge ? small != UINT32_MAX : small == UINT32_MAX);
        uint32_t kept = 0;
        for (uint32_t k = 0; !gone && f->merge && k < f->part_count; k++) {
            uint32_t j = surf_grid_nearest(s, s->flat, &f->part[k], tol, big, s->taken);
            if (j == UINT32_MAX)
                continue;
            s->taken[j] = (uint8_t)(1 + i);
            f->part[kept++] = *s->flat[j].ball;
        }
        if (f->merge && 2 * kept < f->part_count)
            gone = 1;
        if (gone) {
            for (uint32_t j = 0; j < n; j++)
                s->taken[j] = s->taken[j] == 1 + i ? 0 : s->taken[j];
            lava_surface_fade_drop(s, i);
            /* the moved fade (if any) keeps its index in taken[]: renumber it */
            for (uint32_t j = 0; j < n && i < s->fade_count; j++)
                if (s->taken[j] == 1 + s->fade_count)
                    s->taken[j] = (uint8_t)(1 + i);
            continue;
        }
        if (f->merge)
            f->part_count = kept;
    }
    return 0;
}

/* The mix: every group as given, less the balls of parts still merging, which go on as
   groups of their own. */
static int surf_blend_mix(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                          const float *weights, uint32_t n)
{
    uint32_t fi = 0; /* flat index */
    for (uint32_t g = 0; g < count; g++) {
        float w = weights ? weights[g] : 1.0f;
        uint32_t first = fi, taken = 0, m = groups[g].balls ? groups[g].ball_count : 0;
        while (fi < n && s->flat[fi].group == g)
            taken += s->taken[fi++] != 0;
        if (taken == 0) {
            if (surf_mix_group(s, groups[g].balls, 0, m, groups[g].blob_id, w) != 0)
                return -1;
            continue;
        }
        for (uint32_t part = 0; part <= s->fade_count; part++) {
            uint32_t c = 0;
            for (uint32_t j = first; j < fi; j++)
                c += s->taken[j] == part;
            if (c == 0)
                continue;
            int64_t at = surf_mix_reserve(s, c);
            if (at < 0)
                return -1;
            uint32_t k = 0;
            for (uint32_t j = first; j < fi; j++)
                if (s->taken[j] == part)
                    s->mix_balls[at + k++] = *s->flat[j].ball;
            uint32_t id = part ? s->fade[part - 1].small : groups[g].blob_id;
            if (surf_mix_group(s, NULL, (size_t)at, c, id, w) != 0)
                return -1;
        }
    }
    return 0;
}

/* The bridge group of fade i: the small blob's balls and the big one's that reach them, at a
   weight that runs from 1/2 to 1 over the blend (a merge; a split runs back). */
static int surf_blend_bridge(lava_surface *s, uint32_t i, uint32_t count, const float *weights,
                             uint32_t n, float rmax, double now, double span)
{
    const surf_fade *f = &s->fade[i];
    uint32_t big = surf_find_id(s->cur_sorted, count, f->big);
    uint32_t small = f->merge ? UINT32_MAX : surf_find_id(s->cur_sorted, count, f->small);
    /* The small blob's balls, and the big one's that reach them. */
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    uint32_t c = 0;
    for (uint32_t j = 0; j < n; j++)
        if (f->merge ? s->taken[j] == 1 + i : s->flat[j].group == small) {
            const float q[3] = {s->flat[j].ball->x, s->flat[j].ball->y, s->flat[j].ball->z};
            for (int a = 0; a < 3; a++) {
                lo[a] = q[a] < lo[a] ? q[a] : lo[a];
                hi[a] = q[a] > hi[a] ? q[a] : hi[a];
            }
            c++;
        }
    if (c == 0)
        return 0;
    float reach = 2.0f * rmax;
    size_t total = 0;
    for (int pass = 0; pass < 2; pass++) {
        int64_t at = 0;
        if (pass == 1 && (at = surf_mix_reserve(s, total)) < 0)
            return -1;
        size_t k = 0;
        for (uint32_t j = 0; j < n; j++) {
            const lava_ball *b = s->flat[j].ball;
            int in_small = f->merge ? s->taken[j] == 1 + i : s->flat[j].group == small;
            int near = s->flat[j].group == big && b->x >= lo[0] - reach &&
                       b->x <= hi[0] + reach && b->y >= lo[1] - reach &&
                       b->y <= hi[1] + reach && b->z >= lo[2] - reach && b->z <= hi[2] + reach;
            if (!in_small && !near)
                continue;
            if (pass == 1)
                s->mix_balls[at + (int64_t)k] = *b;
            k++;
        }
        total = k;
        if (pass == 1) {
            double e = (now - f->start) / span;
            e = e < 0.0 ? 0.0 : e > 1.0 ? 1.0 : e;
            e = e * e * (3.0 - 2.0 * e);
            /* 1/2: inside the two surfaces (neither field alone reaches the level where
               the pair's sum needs twice it); 1: their merged surface. */
            double bridge = f->merge ? 0.5 + 0.5 * e : 1.0 - 0.5 * e;
            float w = weights ? weights[big] : 1.0f;
            if (surf_mix_group(s, NULL, (size_t)at, (uint32_t)total, f->small,
                               (float)(bridge * w)) != 0)
                return -1;
            s->mix_partner[s->mix_count - 1] = f->big;
        }
    }
    return 0;
}

/* Composes this call's groups with the fades under way: s->mix_groups / mix_weights. Returns
   0, or -1 when out of memory (the caller then surfaces the groups as given). */
int lava_surface_blend(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                       const float *weights, double now, double span)
{
    s->mix_count = 0;
    s->mix_ball_count = 0;
    if (s->have_prev && !(now >= s->prev_time)) {
        while (s->fade_count)
            lava_surface_fade_drop(s, s->fade_count - 1); /* time went back: a new run */
        s->have_prev = 0;
    }
    for (uint32_t i = s->fade_count; i-- > 0;)
        if (!(now - s->fade[i].start < span))
            lava_surface_fade_drop(s, i);

    uint32_t n;
    float rmax;
    if (surf_flatten(s, groups, count, &n, &rmax) != 0)
        return -1;
    float tol = 0.25f * rmax;
    if (tol < SURF_MATCH_MIN_TOL)
        tol = SURF_MATCH_MIN_TOL;
    if (surf_blend_ids(s, groups, count) != 0 ||
        surf_blend_detect(s, groups, count, n, tol, now) != 0 ||
        surf_blend_follow(s, count, n, tol) != 0 ||
        surf_blend_mix(s, groups, count, weights, n) != 0)
        return -1;
    for (uint32_t i = 0; i < s->fade_count; i++)
        if (surf_blend_bridge(s, i, count, weights, n, rmax, now, span) != 0)
            return -1;
    for (uint32_t g = 0; g < s->mix_count; g++)
        if (s->mix_at[g] != SIZE_MAX)
            s->mix_groups[g].balls = s->mix_balls + s->mix_at[g];
    return 0;
}

/* Remembers this call's groups (usable balls, by blob id) for the next call's blending. */
int lava_surface_blend_remember(lava_surface *s, const lava_metaball_group *groups,
                                uint32_t count, double now)
{
    s->have_prev = 0;
    size_t total = 0;
    for (uint32_t g = 0; g < count; g++)
        total += groups[g].balls ? groups[g].ball_count : 0;
    void *p = s->prev_balls;
    if (surf_grow(&p, &s->prev_ball_cap, total + 1, sizeof *s->prev_balls) != 0)
        return -1;
    s->prev_balls = p;
    p = s->prev_flat;
    if (surf_grow(&p, &s->prev_flat_cap, total + 1, sizeof *s->prev_flat) != 0)
        return -1;
    s->prev_flat = p;
    uint32_t **arr[3] = {&s->prev_id, &s->prev_first, &s->prev_n};
    size_t cap = s->prev_group_cap;
    for (int k = 0; k < 3; k++) {
        cap = s->prev_group_cap; /* the same growth for all three */
        p = *arr[k];
        if (surf_grow(&p, &cap, (size_t)count + 1, sizeof(uint32_t)) != 0)
            return -1;
        *arr[k] = p;
    }
    s->prev_group_cap = cap;
    uint32_t k = 0;
    for (uint32_t g = 0; g < count; g++) {
        s->prev_id[g] = groups[g].blob_id;
        s->prev_first[g] = k;
        for (uint32_t j = 0; groups[g].balls && j < groups[g].ball_count; j++)
            if (surf_ball_ok(&groups[g].balls[j])) {
                s->prev_balls[k] = groups[g].balls[j];
                s->prev_flat[k].group = g;
                k++;
            }
        s->prev_n[g] = k - s->prev_first[g];
    }
    for (uint32_t j = 0; j < k; j++)
        s->prev_flat[j].ball = &s->prev_balls[j];
    s->prev_ball_count = k;
    s->prev_count = count;
    s->prev_time = now;
    s->have_prev = 1;
    return 0;
}
