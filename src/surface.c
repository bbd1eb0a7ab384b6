/* Isosurface extractor: per-group marching cubes seeded from the balls and flood-filled over
   surface cells only. The field (value, gradient, temperature) is held in dense 8^3 bricks of
   lattice corners, each filled on first touch by splatting the balls near it (found through a
   ball bucket grid) and found through a hash table; vertices are welded per edge in the
   brick of the edge's lower corner. */
#include "surface_internal.h"

lava_surface_options lava_surface_options_default(void)
{
    lava_surface_options o;
    memset(&o, 0, sizeof o);
    o.cell_size = LAVA_SURFACE_DEFAULT_CELL;
    o.min_cell = LAVA_SURFACE_DEFAULT_MIN_CELL;
    o.max_cell = LAVA_SURFACE_DEFAULT_MAX_CELL;
    o.threshold = LAVA_SURFACE_DEFAULT_THRESHOLD;
    o.y_min = -INFINITY;
    o.y_max = INFINITY;
    o.max_triangles = LAVA_SURFACE_DEFAULT_MAX_TRIANGLES;
    o.max_cells = LAVA_SURFACE_DEFAULT_MAX_CELLS;
    o.group_weights = NULL;
    return o;
}

lava_surface *lava_surface_create(void)
{
    lava_surface *s = calloc(1, sizeof *s);
    if (!s)
        return NULL;
    s->gen = 1;
    lava_surface_cube_tables(s);
    return s;
}

void lava_surface_destroy(lava_surface *s)
{
    if (!s)
        return;
    free(s->sweep_groups);
    free(s->sweep_balls);
    free(s->sweep_axis);
    free(s->sweep_key);
    free(s->bricks.slots);
    for (uint32_t i = 0; i < s->brick_alloc; i++)
        free(s->brick[i]);
    free(s->brick);
    free(s->bx);
    free(s->by);
    free(s->bz);
    free(s->br2);
    free(s->binv);
    free(s->bt);
    free(s->bw);
    free(s->tmp_w);
    free(s->bseed);
    free(s->tmp_seed);
    void *store[] = {s->pre_balls, s->pre_w, s->pre_seed, s->pre_first, s->pre_count,
                     s->pre_group_balls, s->pre_box, s->pre_level, s->pre_rmax,
                     s->mix_partner_of};
    for (size_t i = 0; i < sizeof store / sizeof store[0]; i++)
        free(store[i]);
    free(s->node_acc);
    free(s->tmp);
    free(s->tmp_bucket);
    free(s->bucket_start);
    free(s->stack);
    free(s->sag);
    free(s->grad_len);
    for (int k = 0; k < 2; k++) {
        free(s->level_id[k]);
        free(s->level_val[k]);
    }
    while (s->fade_count)
        free(s->fade[--s->fade_count].part);
    void *blend[] = {s->prev_balls, s->prev_flat, s->flat, s->prev_id, s->prev_first, s->prev_n,
                     s->prev_sorted, s->cur_sorted, s->cur_ids, s->grid.slots, s->grid_next,
                     s->taken, s->mix_groups, s->mix_weights, s->mix_at, s->mix_balls,
                     s->mix_partner};
    for (size_t i = 0; i < sizeof blend / sizeof blend[0]; i++)
        free(blend[i]);
    free(s);
}

static double surf_clamp(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
}

/* The lattice of the groups that follow: cell h, and the visible cell rows, j*h < y_hi and
   (j+1)*h > y_lo. */
static void surf_set_cell(lava_surface *s, double h)
{
    s->h = (float)h;
    for (int d = 1; d < 8; d++)
        s->inv_edge2[d] = 1.0f / (s->h * s->h * (float)((d & 1) + ((d >> 1) & 1) + (d >> 2)));
    double jl = floor(s->y_lo / h), jh = ceil(s->y_hi / h) - 1.0;
    s->j_min = (int)surf_clamp(jl, -LATTICE_SAFE, LATTICE_SAFE);
    s->j_max = (int)surf_clamp(jh, -LATTICE_SAFE, LATTICE_SAFE);
}

/* Takes the call's options into s: the cell bounds and cell, the threshold and the visible
   rows, each clamped (and flagged in s->rep) where unusable, and the caps. */
static void surf_setup(lava_surface *s, const lava_surface_options *o, lava_geometry *out,
                       double *cell_out, double *thr_out, double *y0_out, double *y1_out)
{
    /* Bounds, then the cell inside them. */
    double lo = o->min_cell, hi = o->max_cell;
    if (!isfinite(lo))
        lo = LAVA_SURFACE_DEFAULT_MIN_CELL;
    if (!isfinite(hi))
        hi = LAVA_SURFACE_DEFAULT_MAX_CELL;
    if (lo > hi) {
        double t = lo;
        lo = hi;
        hi = t;
    }
    lo = surf_clamp(lo, LAVA_SURFACE_HARD_MIN_CELL, LAVA_SURFACE_HARD_MAX_CELL);
    hi = surf_clamp(hi, LAVA_SURFACE_HARD_MIN_CELL, LAVA_SURFACE_HARD_MAX_CELL);
    if (lo != o->min_cell || hi != o->max_cell)
        s->rep.flags |= LAVA_SURFACE_BOUNDS_CLAMPED;
    double cell = o->cell_size;
    if (!isfinite(cell) || cell <= 0.0)
        cell = LAVA_SURFACE_DEFAULT_CELL;
    cell = surf_clamp(cell, lo, hi);
    if (cell != o->cell_size)
        s->rep.flags |= LAVA_SURFACE_CELL_CLAMPED;
    double thr = o->threshold;
    if (!isfinite(thr))
        thr = LAVA_SURFACE_DEFAULT_THRESHOLD;
    thr = surf_clamp(thr, 1e-3, 1e3);
    if (thr != o->threshold)
        s->rep.flags |= LAVA_SURFACE_THRESHOLD_CLAMPED;
    double y0 = isnan(o->y_min) ? -INFINITY : o->y_min;
    double y1 = isnan(o->y_max) ? INFINITY : o->y_max;
    if (isnan(o->y_min) || isnan(o->y_max))
        s->rep.flags |= LAVA_SURFACE_OPTIONS_CLAMPED;

    s->y_lo = y0;
    s->y_hi = y1;
    s->cell_min = lo;
    surf_set_cell(s, cell);
    s->max_triangles = o->max_triangles ? o->max_triangles : LAVA_SURFACE_DEFAULT_MAX_TRIANGLES;
    if (s->max_triangles > LAVA_SURFACE_HARD_MAX_TRIANGLES)
        s->max_triangles = LAVA_SURFACE_HARD_MAX_TRIANGLES;
    s->max_cells = o->max_cells ? o->max_cells : LAVA_SURFACE_DEFAULT_MAX_CELLS;
    if (s->max_cells > LAVA_SURFACE_HARD_MAX_CELLS)
        s->max_cells = LAVA_SURFACE_HARD_MAX_CELLS;
    s->brick_limit = (uint32_t)(s->max_cells / SURF_CELLS_PER_BRICK) + SURF_MIN_BRICKS;
    double scale = o->support_scale, vb = o->ball_volume;
    if (scale == 0.0)
        scale = 1.0;
    if (!(scale >= 1.0 && scale <= LAVA_SURFACE_MAX_SUPPORT_SCALE) ||
        !(vb >= 0.0 && vb < INFINITY)) {
        s->rep.flags |= LAVA_SURFACE_OPTIONS_CLAMPED;
        scale = isnan(scale) ? 1.0 : surf_clamp(scale, 1.0, LAVA_SURFACE_MAX_SUPPORT_SCALE);
        vb = vb > 0.0 && vb < INFINITY ? vb : 0.0;
    }
    s->support_scale = (float)scale;
    s->ball_volume = vb;
    double per_radius = o->cells_per_radius == 0.0 ? LAVA_SURFACE_CELLS_PER_RADIUS
                                                    : o->cells_per_radius;
    if (!(per_radius >= 1.0 && per_radius <= 8.0)) {
        s->rep.flags |= LAVA_SURFACE_OPTIONS_CLAMPED;
        per_radius = isnan(per_radius) ? LAVA_SURFACE_CELLS_PER_RADIUS
                                       : surf_clamp(per_radius, 1.0, 8.0);
    }
    s->cells_per_radius = per_radius;
    s->out = out;
    s->stop = 0;
    s->rep.cell_size = cell;
    s->rep.threshold = thr;
    *cell_out = cell;
    *thr_out = thr;
    *y0_out = y0;
    *y1_out = y1;
}

/* Forgets the group's vertices from v0 and triangles from i0 on (a pass to be redone at
   another level): the bricks keep their field, lose their vertices and visits. */
static void surf_group_undo(lava_surface *s, uint32_t v0, uint32_t i0, uint32_t vertices,
                            uint32_t triangles)
{
    s->out->vertex_count = v0;
    s->out->index_count = i0;
    s->rep.vertices = vertices;
    s->rep.triangles = triangles;
    for (uint32_t u = 0; u < s->brick_used; u++) {
        memset(s->brick[u]->vid, 0xFF, sizeof s->brick[u]->vid);
        memset(s->brick[u]->visited, 0, sizeof s->brick[u]->visited);
    }
}

/* Whether the group's vertices from v0 on keep clear of the visible rows' ends (a surface
   the y range cuts is open there). */
static int surf_group_closed(const lava_surface *s, uint32_t v0)
{
    const float y_lo = (float)((s->j_min + 1) * (double)s->h),
                y_hi = (float)(s->j_max * (double)s->h);
    for (uint32_t v = v0; v < s->out->vertex_count; v++) {
        float y = s->out->vertices[v].position[1];
        if (!(y > y_lo && y < y_hi))
            return 0;
    }
    return s->out->vertex_count > v0;
}

/* The group's field at its heaviest balls' centres, the most of it: its interior level
   (at most SURF_PEAK_PROBES of them, evaluated directly, so no interior brick is filled). */
#define SURF_PEAK_PROBES 32
static float surf_group_peak(const lava_surface *s)
{
    uint32_t n = s->ball_count;
    float heaviest = 0.0f;
    uint32_t heavy = 0;
    for (uint32_t i = 0; i < n; i++)
        heaviest = s->bw[i] > heaviest ? s->bw[i] : heaviest;
    for (uint32_t i = 0; i < n; i++)
        heavy += s->bw[i] >= 0.75f * heaviest;
    uint32_t stride = heavy > SURF_PEAK_PROBES ? heavy / SURF_PEAK_PROBES : 1, seen = 0;
    float peak = 0.0f;
    for (uint32_t i = 0; i < n; i++) {
        if (!(s->bw[i] >= 0.75f * heaviest) || seen++ % stride != 0)
            continue;
        const float p[3] = {s->bx[i], s->by[i], s->bz[i]};
        float f = lava_surface_field_at(s, p);
        peak = f > peak ? f : peak;
    }
    return peak;
}

/* Newton passes over one group before its volume counts as its wax's: a blob seen last call
   starts at its kept level and is redone only when that is off by more than the first of
   these; a new one is solved to the second. */
#define SURF_VOLUME_KEPT_TOLERANCE 0.03
#define SURF_VOLUME_NEW_TOLERANCE 0.01
#define SURF_VOLUME_MAX_PASSES 4
/* A small group may take more passes: its first level is a guess, or an old one (a blob
   that split keeps its id and its level with a fraction of its balls), and near a blob's
   peak its volume falls so steeply that Newton's steps in volume undershoot and crawl. Four
   passes left a one-ball drop at three times its wax (the low level, seed 2, sampled each
   second from 50 to 100 s: worst blob 212%; with ten, 3%: test_wax_shape), and a small
   group's passes cost little (300 s of that lamp's frames took 2 to 4% longer). */
#define SURF_VOLUME_SMALL_BALLS 32
#define SURF_VOLUME_SMALL_PASSES 10

/* The blob that blob `id` is being blended out of (a split) or into (a merge, *merge set),
   or UINT32_MAX when it is in no fade. */
static uint32_t surf_fade_partner(const lava_surface *s, uint32_t id, int *merge)
{
    for (uint32_t f = 0; f < s->fade_count; f++)
        if (s->fade[f].small == id) {
            if (merge)
                *merge = s->fade[f].merge;
            return s->fade[f].big;
        }
    return UINT32_MAX;
}

/* The level (before the group's weight divides it) a group starts its passes at: its blob's
   level from the last call (tolerance then SURF_VOLUME_KEPT_TOLERANCE), else a guess from
   the loaded group's peak (s->peak). A bridge takes the higher of its pair's. */
static double surf_first_level(const lava_surface *s, const lava_metaball_group *g, double thr,
                               uint32_t partner, double radius, double *tolerance)
{
    double kept = lava_surface_level_recall(s, g->blob_id);
    if (partner != UINT32_MAX) {
        /* The higher of the pair's levels keeps the bridge inside both surfaces until its
           weight makes it their joint surface. */
        double other = lava_surface_level_recall(s, partner);
        kept = other > kept ? other : kept;
    }
    *tolerance = SURF_VOLUME_NEW_TOLERANCE;
    if (kept > 0.0) {
        *tolerance = SURF_VOLUME_KEPT_TOLERANCE;
        return kept;
    }
    uint32_t parent = surf_fade_partner(s, g->blob_id, NULL);
    if (parent != UINT32_MAX && (kept = lava_surface_level_recall(s, parent)) > 0.0) {
        /* A blob just split off starts as its parent drew it: at the parent's level. */
        *tolerance = SURF_VOLUME_KEPT_TOLERANCE;
        return kept;
    }
    /* A blob much smaller than the support is one ball's field, whose level at the blob's
       radius r is (1 - r^2/R^2)^3 of its peak; a large one's edge is where the field is
       about half its interior's (threshold's default 0.5). */
    double a = 1.0 - radius * radius / ((double)s->rmax * s->rmax);
    double lone = a > 0.0 ? a * a * a : 0.0;
    return (lone > thr ? lone : thr) * s->peak;
}

/* Room for a contact call's store of `total` groups; -1 when out of memory. */
static int surf_reserve_groups(lava_surface *s, uint32_t total)
{
    if (total <= s->pre_group_cap)
        return 0;
    size_t cap = s->pre_group_cap ? s->pre_group_cap : 16;
    while (cap < total)
        cap *= 2;
    uint32_t **u[4] = {&s->pre_first, &s->pre_count, &s->pre_group_balls, &s->mix_partner_of};
    for (int i = 0; i < 4; i++) {
        uint32_t *q = realloc(*u[i], cap * sizeof **u[i]);
        if (!q)
            return -1;
        *u[i] = q;
    }
    float *box = realloc(s->pre_box, cap * 9 * sizeof *box);
    if (!box)
        return -1;
    s->pre_box = box;
    float **f[2] = {&s->pre_level, &s->pre_rmax};
    for (int i = 0; i < 2; i++) {
        float *q = realloc(*f[i], cap * sizeof **f[i]);
        if (!q)
            return -1;
        *f[i] = q;
    }
    s->pre_group_cap = cap;
    return 0;
}

/* A blending blob's level for the next call: from `level` towards `target` by at most the
   factor SURF_LEVEL_RATE allows over the time since the last call (the whole way when the
   time is unknown). */
#define SURF_LEVEL_RATE 6.0 /* per second, in log of the level: a factor 8 in 0.35 s */
static double surf_level_step(const lava_surface *s, double level, double target)
{
    double dt = s->have_prev ? s->now - s->prev_time : 0.0;
    if (!(dt > 0.0) || !(level > 0.0) || !(target > 0.0))
        return target;
    double most = exp(SURF_LEVEL_RATE * dt);
    return surf_clamp(target, level / most, level * most);
}

/* Whether blobs a and b (bridge: either is a blending bridge) may press on each other: not
   a bridge, not the same blob, not a pair being blended into one or out of one. */
static int surf_may_touch(const lava_surface *s, uint32_t a, uint32_t b, int a_bridge,
                          int b_bridge)
{
    if (a_bridge || b_bridge || a == b)
        return 0;
    for (uint32_t f = 0; f < s->fade_count; f++) {
        uint32_t x = s->fade[f].big, y = s->fade[f].small;
        if ((x == a && y == b) || (x == b && y == a))
            return 0;
    }
    return 1;
}

/* Appends the loaded group's nodes (SoA [0, n), none for a skipped group) to the store as
   group `gi`, with its level over its weight; -1 when out of memory. */
static int surf_store_group(lava_surface *s, uint32_t gi, uint32_t n, const float centroid[3],
                            double level)
{
    size_t at = 0;
    if (gi > 0)
        at = (size_t)s->pre_first[gi - 1] + s->pre_count[gi - 1];
    void *p = s->pre_balls;
    size_t cap = s->pre_cap;
    if (surf_grow(&p, &cap, at + n + 1, sizeof *s->pre_balls) != 0)
        return -1;
    s->pre_balls = p;
    p = s->pre_w;
    size_t cap_w = s->pre_cap;
    if (surf_grow(&p, &cap_w, at + n + 1, sizeof *s->pre_w) != 0)
        return -1;
    s->pre_w = p;
    p = s->pre_seed;
    if (surf_grow(&p, &s->pre_cap, at + n + 1, sizeof *s->pre_seed) != 0)
        return -1;
    s->pre_seed = p;
    for (uint32_t i = 0; i < n; i++) {
        s->pre_balls[at + i] = (lava_ball){s->bx[i], s->by[i], s->bz[i], sqrtf(s->br2[i]),
                                           s->bt[i]};
        s->pre_w[at + i] = s->bw[i];
        s->pre_seed[at + i] = s->bseed[i];
    }
    s->pre_first[gi] = (uint32_t)at;
    s->pre_count[gi] = n;
    s->pre_group_balls[gi] = s->group_balls;
    float *box = &s->pre_box[(size_t)gi * 9];
    for (int k = 0; k < 3 && n > 0; k++) {
        box[k] = s->lo[k];
        box[3 + k] = s->hi[k];
        box[6 + k] = centroid[k];
    }
    s->pre_level[gi] = (float)level;
    s->pre_rmax[gi] = s->rmax;
    return 0;
}

/* Loads group gi from the store, and after its nodes the other blobs' that may press on it
   and reach its nodes' reach, each weighted over its own level. -1 when out of memory. */
static int64_t surf_load_stored(lava_surface *s, uint32_t gi, uint32_t total,
                                const lava_metaball_group *all, const uint32_t *partner,
                                float centroid[3])
{
    uint32_t n = s->pre_count[gi], first = s->pre_first[gi];
    size_t stored = (size_t)s->pre_first[total - 1] + s->pre_count[total - 1];
    if (stored > UINT32_MAX - 1 || lava_surface_reserve_balls(s, (uint32_t)stored + 1) != 0)
        return -1;
    const float *box = &s->pre_box[(size_t)gi * 9];
    if (lava_surface_load_nodes(s, s->pre_balls + first, s->pre_w + first,
                                s->pre_seed + first, n, box, box + 3, s->pre_rmax[gi]) != 0)
        return -1;
    s->group_balls = s->pre_group_balls[gi];
    for (int k = 0; k < 3; k++)
        centroid[k] = box[6 + k];
    uint32_t k = n, a = all[gi].blob_id;
    float reach = s->pre_rmax[gi];
    for (int c = 0; c < 3; c++) {
        s->other_lo[c] = INFINITY;
        s->other_hi[c] = -INFINITY;
    }
    s->other_rmax = 0.0f;
    for (uint32_t o = 0; o < total; o++) {
        if (o == gi || s->pre_count[o] == 0 ||
            !surf_may_touch(s, a, all[o].blob_id, partner[gi] != UINT32_MAX,
                            partner[o] != UINT32_MAX))
            continue;
        const float *ob = &s->pre_box[(size_t)o * 9];
        float r = s->pre_rmax[o], gap = reach + r;
        if (ob[0] > box[3] + gap || ob[3] < box[0] - gap || ob[1] > box[4] + gap ||
            ob[4] < box[1] - gap || ob[2] > box[5] + gap || ob[5] < box[2] - gap)
            continue;
        float inv_level = s->pre_level[o] > 0.0f ? 1.0f / s->pre_level[o] : 0.0f;
        for (uint32_t i = s->pre_first[o]; i < s->pre_first[o] + s->pre_count[o]; i++) {
            const lava_ball *b = &s->pre_balls[i];
            if (b->x > box[3] + gap || b->x < box[0] - gap || b->y > box[4] + gap ||
                b->y < box[1] - gap || b->z > box[5] + gap || b->z < box[2] - gap)
                continue;
            s->bx[k] = b->x;
            s->by[k] = b->y;
            s->bz[k] = b->z;
            s->br2[k] = b->radius * b->radius;
            s->binv[k] = 1.0f / s->br2[k];
            s->bt[k] = 0.0f;
            s->bw[k] = s->pre_w[i] * inv_level;
            s->bseed[k] = SURF_SEED_NONE;
            const float q[3] = {b->x, b->y, b->z};
            for (int c = 0; c < 3; c++) {
                s->other_lo[c] = q[c] < s->other_lo[c] ? q[c] : s->other_lo[c];
                s->other_hi[c] = q[c] > s->other_hi[c] ? q[c] : s->other_hi[c];
            }
            s->other_rmax = b->radius > s->other_rmax ? b->radius : s->other_rmax;
            k++;
        }
    }
    s->other_count = k - n;
    return n;
}

void lava_surface_fields_free(lava_surface_fields *f)
{
    if (!f)
        return;
    free(f->nodes);
    free(f->groups);
    memset(f, 0, sizeof *f);
}

/* Records the loaded group as it was just surfaced (its nodes, the others that pressed on it,
   its level and its triangles from index i0 on) into s->fields. */
static void surf_record_field(lava_surface *s, uint32_t n, uint32_t i0)
{
    lava_surface_fields *f = s->fields;
    size_t need = f->node_count + n + s->other_count;
    void *p = f->nodes;
    if (surf_grow(&p, &f->node_cap, need, sizeof *f->nodes) != 0) {
        f->out_of_memory = 1;
        return;
    }
    f->nodes = p;
    size_t cap = f->group_cap;
    p = f->groups;
    if (surf_grow(&p, &cap, (size_t)f->group_count + 1, sizeof *f->groups) != 0) {
        f->out_of_memory = 1;
        return;
    }
    f->groups = p;
    f->group_cap = (uint32_t)cap;
    for (uint32_t i = 0; i < n + s->other_count; i++)
        f->nodes[f->node_count + i] = (lava_surface_node){s->bx[i], s->by[i], s->bz[i],
                                                          sqrtf(s->br2[i]), s->bw[i],
                                                          i < n ? s->bt[i] : 0.0f};
    f->groups[f->group_count++] = (lava_surface_group_field){
        (uint32_t)f->node_count, n, s->other_count, s->level, s->h, i0, s->out->index_count};
    f->node_count = need;
}

/* Surfaces one loaded group (n balls or nodes about centroid, and s->other_count other
   blobs' after them) of weight w in (0, 1] (partner: for a blending bridge, the blob_id of
   the blob it joins g's to, else UINT32_MAX); -1 when out of memory. */
static int surf_group(lava_surface *s, const lava_metaball_group *g, double w, double thr,
                      uint32_t partner, int64_t n, const float centroid[3])
{
    s->rep.balls_used += s->group_balls;
    s->rep.groups_surfaced++;
    int volume_true = s->ball_volume > 0.0, bridge = partner != UINT32_MAX;
    const double target = (double)s->group_balls * s->ball_volume;
    const double radius = cbrt(target * 3.0 / (4.0 * M_PI)); /* of a sphere of its wax */
    if (volume_true) {
        /* A blob a few cells across would be a faceted lump, and its volume a poor match:
           small blobs get cells a fraction of their radius. */
        double h = radius / s->cells_per_radius;
        h = h < s->cell_min ? s->cell_min : h;
        surf_set_cell(s, h < s->rep.cell_size ? h : s->rep.cell_size);
    }
    lava_surface_new_generation(s);
    float extent = 0.0f;
    for (uint32_t i = 0; i < (uint32_t)n; i++) {
        float dx = s->bx[i] - centroid[0], dy = s->by[i] - centroid[1],
              dz = s->bz[i] - centroid[2];
        float d = sqrtf(dx * dx + dy * dy + dz * dz);
        extent = d > extent ? d : extent;
    }

    double level = thr / w, kept = 0.0, tolerance = SURF_VOLUME_NEW_TOLERANCE;
    int solve = 0;
    /* A blob being blended out of or into another moves its level towards its own (a
       split) or the other's (a merge) gradually, so that it grows out of its parent or
       shrinks into the blob it joins instead of jumping at either end of the blend. */
    int merge = 0;
    uint32_t fading = bridge ? UINT32_MAX : surf_fade_partner(s, g->blob_id, &merge);
    if (volume_true) {
        s->peak = surf_group_peak(s);
        kept = surf_first_level(s, g, thr, partner, radius, &tolerance);
        level = kept / w;
        solve = !bridge && w >= 1.0;
    }
    const uint32_t group_i0 = s->out->index_count;
    const int max_passes = s->group_balls <= SURF_VOLUME_SMALL_BALLS ? SURF_VOLUME_SMALL_PASSES
                                                                     : SURF_VOLUME_MAX_PASSES;
    for (int pass = 1;; pass++) {
        uint32_t v0 = s->out->vertex_count, i0 = s->out->index_count;
        uint32_t vertices = s->rep.vertices, triangles = s->rep.triangles;
        s->level = (float)level;
        s->group_v0 = v0;
        if (s->other_count)
            lava_surface_contact_relevel(s); /* bricks of an earlier pass */
        for (uint32_t i = 0; i < (uint32_t)n && !s->stop; i++)
            lava_surface_seed(s, i, 2.0f * extent);
        lava_surface_settle(s, v0, i0);
        if (!solve || s->stop || !surf_group_closed(s, v0))
            break; /* only a whole group's closed surface has a volume to match */
        s->rep.passes++;
        double slope;
        double v = lava_surface_group_volume(s, i0, &slope), err = v / target - 1.0;
        double next = level;
        if (slope < 0.0 && isfinite(slope) && isfinite(v))
            next = level + (v - target) / -slope;
        /* Newton's step stays within a factor 2 and below the group's peak. */
        double top = 0.999 * s->peak, bottom = 0.02 * s->peak;
        next = surf_clamp(next, 0.5 * level, 2.0 * level);
        next = surf_clamp(next, bottom, top > bottom ? top : bottom);
        kept = next;
        if (fading != UINT32_MAX) {
            double toward = merge ? lava_surface_level_recall(s, fading) : next;
            kept = surf_level_step(s, level, toward > 0.0 ? toward : next);
            break; /* drawn as it is: the next frames take it the rest of the way */
        }
        if (fabs(err) <= tolerance || pass == max_passes) {
            s->rep.groups_volume_true++;
            s->rep.volume_enclosed += v;
            s->rep.volume_wax += target;
            if (fabs(err) > s->rep.volume_error_max)
                s->rep.volume_error_max = fabs(err);
            break;
        }
        surf_group_undo(s, v0, i0, vertices, triangles);
        level = next;
    }
    if (bridge)
        s->rep.bridge_triangles += (s->out->index_count - group_i0) / 3;
    if (s->fields)
        surf_record_field(s, (uint32_t)n, group_i0);
    if (volume_true && !bridge && lava_surface_level_keep(s, g->blob_id, (float)kept) != 0) {
        surf_fail_oom(s);
        return -1;
    }
    return 0;
}

int lava_surface_build(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                       const lava_surface_options *opt, lava_geometry *out,
                       lava_surface_report *report)
{
    if (report)
        memset(report, 0, sizeof *report);
    if (!s || !out)
        return -1;
    lava_surface_options o = opt ? *opt : lava_surface_options_default();
    if (!o.append)
        lava_geometry_clear(out);
    s->fields = o.fields;
    if (s->fields) {
        s->fields->node_count = 0;
        s->fields->group_count = 0;
        s->fields->out_of_memory = 0;
    }
    memset(&s->rep, 0, sizeof s->rep);
    lava_surface_report *r = &s->rep;

    double cell, thr, y0, y1;
    surf_setup(s, &o, out, &cell, &thr, &y0, &y1);
    s->now = o.time;

    /* With blending, the groups surfaced are this call's composed with the fades under way. */
    const lava_metaball_group *all = groups;
    const float *weights = o.group_weights;
    uint32_t total = count;
    int blending = groups && o.blend_time > 0.0 && isfinite(o.blend_time) && isfinite(o.time);
    if (blending) {
        if (lava_surface_blend(s, groups, count, o.group_weights, o.time, o.blend_time) == 0) {
            all = s->mix_groups;
            weights = s->mix_weights;
            total = s->mix_count;
        } else {
            r->flags |= LAVA_SURFACE_OUT_OF_MEMORY; /* drawn unblended */
        }
    } else {
        while (s->fade_count)
            lava_surface_fade_drop(s, s->fade_count - 1);
        s->have_prev = 0;
    }

    /* With ball_volume, blobs press on each other: every group is loaded first, so that
       each can be surfaced against the others near it. */
    int contact = s->ball_volume > 0.0 && all && total > 1;
    if (contact && surf_reserve_groups(s, total) != 0) {
        r->flags |= LAVA_SURFACE_OUT_OF_MEMORY;
        contact = 0;
    }
    for (int phase = contact ? 0 : 1; phase < 2; phase++)
        for (uint32_t gi = 0; all && gi < total && !s->stop; gi++) {
            const lava_metaball_group *g = &all[gi];
            double w = 1.0;
            if (weights) {
                w = weights[gi];
                if (!(w >= 0.0 && w <= 1.0)) {
                    w = isnan(w) ? 1.0 : surf_clamp(w, 0.0, 1.0);
                    if (phase == 1)
                        r->flags |= LAVA_SURFACE_OPTIONS_CLAMPED;
                }
            }
            uint32_t partner =
                blending && all == s->mix_groups ? s->mix_partner[gi] : UINT32_MAX;
            if (phase == 0)
                s->mix_partner_of[gi] = partner;
            float centroid[3];
            int64_t n;
            if (phase == 1 && contact) {
                if (s->pre_count[gi] == 0)
                    continue; /* skipped and counted when loading */
                n = surf_load_stored(s, gi, total, all, s->mix_partner_of, centroid);
            } else {
                if (!g->balls || g->ball_count == 0 || w <= 0.0 || s->j_min > s->j_max) {
                    r->groups_skipped++;
                    if (phase == 0 && surf_store_group(s, gi, 0, NULL, 0.0) != 0) {
                        surf_fail_oom(s);
                        break;
                    }
                    continue;
                }
                uint32_t bad;
                surf_set_cell(s, cell);
                n = lava_surface_load_group(s, g, y0 - cell, y1 + cell, centroid, &bad);
                r->balls_skipped += bad;
                if (n == 0)
                    r->groups_skipped++;
            }
            if (n < 0) {
                surf_fail_oom(s);
                break;
            }
            if (phase == 0) {
                double tolerance, level = 0.0;
                if (n > 0) {
                    s->peak = surf_group_peak(s);
                    double radius = cbrt((double)s->group_balls * s->ball_volume * 3.0 /
                                         (4.0 * M_PI));
                    level = surf_first_level(s, g, thr, partner, radius, &tolerance) / w;
                }
                if (surf_store_group(s, gi, (uint32_t)n, centroid, level) != 0) {
                    surf_fail_oom(s);
                    break;
                }
                continue;
            }
            if (n == 0)
                continue;
            if (!contact)
                s->other_count = 0;
            if (surf_group(s, g, w, thr, partner, n, centroid) != 0)
                break;
            if (contact)
                s->pre_level[gi] = s->level; /* the groups after see it as drawn */
        }
    if (s->ball_volume > 0.0)
        lava_surface_level_turn(s);
    if (blending && lava_surface_blend_remember(s, groups, count, o.time) != 0)
        r->flags |= LAVA_SURFACE_OUT_OF_MEMORY;
    if (report)
        *report = *r;
    return (r->flags & LAVA_SURFACE_OUT_OF_MEMORY) ? -1 : 0;
}

double lava_surface_cell_for_view(double bottle_height_cm, double bottle_pixels,
                                  double pixels_per_cell)
{
    if (!(bottle_height_cm > 0.0) || !(bottle_pixels > 0.0) || !(pixels_per_cell > 0.0) ||
        !isfinite(bottle_height_cm) || !isfinite(bottle_pixels) || !isfinite(pixels_per_cell))
        return LAVA_SURFACE_DEFAULT_CELL;
    double c = bottle_height_cm / bottle_pixels * pixels_per_cell;
    if (!isfinite(c))
        return LAVA_SURFACE_DEFAULT_CELL;
    return surf_clamp(c, LAVA_SURFACE_DEFAULT_MIN_CELL, LAVA_SURFACE_DEFAULT_MAX_CELL);
}

double lava_surface_field(const lava_ball *balls, uint32_t count, double weight,
                          const double p[3], double grad[3], double *temperature)
{
    double w = isnan(weight) ? 1.0 : surf_clamp(weight, 0.0, 1.0);
    double sum = 0.0, ts = 0.0, g[3] = {0.0, 0.0, 0.0};
    for (uint32_t i = 0; balls && p && i < count; i++) {
        const lava_ball *b = &balls[i];
        if (!surf_ball_ok(b))
            continue;
        double d[3] = {p[0] - b->x, p[1] - b->y, p[2] - b->z};
        double inv = 1.0 / ((double)b->radius * b->radius);
        double a = 1.0 - (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) * inv;
        if (a <= 0.0)
            continue;
        double k = a * a * a, dk = -6.0 * a * a * inv;
        sum += k;
        ts += k * surf_temperature(b->temperature);
        for (int c = 0; c < 3; c++)
            g[c] += dk * d[c];
    }
    if (grad)
        for (int c = 0; c < 3; c++)
            grad[c] = w * g[c];
    if (temperature)
        *temperature = sum > 0.0 ? ts / sum : 0.0;
    return w * sum;
}

double lava_surface_iso_radius(double support_radius, double threshold, double weight)
{
    double w = isnan(weight) ? 1.0 : surf_clamp(weight, 0.0, 1.0);
    if (!(support_radius > 0.0) || !isfinite(support_radius) || !(threshold > 0.0) ||
        threshold >= w)
        return 0.0;
    return support_radius * sqrt(1.0 - cbrt(threshold / w));
}
