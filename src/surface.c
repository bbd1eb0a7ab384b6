/* Isosurface extractor: per-group marching cubes seeded from the balls and flood-filled over
   surface cells only. The field (value, gradient, temperature) is held in dense 8^3 bricks of
   lattice corners, each filled on first touch by splatting the balls near it (found through a
   ball bucket grid) and found through a hash table; vertices are welded per edge in the
   brick of the edge's lower corner. */
#include "surface.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Lattice coordinates are packed 20 bits per axis into one 64-bit key; balls are limited to
   LAVA_SURFACE_MAX_COORD and cells to >= LAVA_SURFACE_HARD_MIN_CELL, which keeps every cell
   the extractor can reach well inside +-LATTICE_HALF. */
#define LATTICE_HALF (1 << 19)
#define LATTICE_SAFE (LATTICE_HALF - 64)

/* ---- Generation-stamped open-addressing hash tables ----------------------------------------
   A slot is live only when its gen equals the table owner's current generation, so starting a
   new group empties every table in O(1) and memory is kept for the next call. */

typedef struct surf_slot {
    uint64_t key;
    uint32_t gen;
    uint32_t val;
} surf_slot;

typedef struct surf_table {
    surf_slot *slots;
    uint32_t mask;  /* capacity - 1; capacity is a power of two (0 slots: mask unused) */
    uint32_t count; /* live slots in the current generation */
} surf_table;

static inline uint32_t surf_hash(uint64_t k)
{
    k ^= k >> 30; /* splitmix64's finaliser: lattice keys differ in few, structured bits */
    k *= 0xBF58476D1CE4E5B9ull;
    k ^= k >> 27;
    k *= 0x94D049BB133111EBull;
    k ^= k >> 31;
    return (uint32_t)k;
}

/* Doubles the table, rehashing the live slots. */
static int surf_table_grow(surf_table *t, uint32_t gen)
{
    uint64_t cap = t->slots ? (uint64_t)t->mask + 1 : 0;
    uint64_t ncap = cap ? cap * 2 : 1024;
    if (ncap > (1ull << 31))
        return -1;
    surf_slot *ns = calloc((size_t)ncap, sizeof *ns);
    if (!ns)
        return -1;
    uint32_t nmask = (uint32_t)(ncap - 1);
    for (uint64_t i = 0; i < cap; i++) {
        const surf_slot *o = &t->slots[i];
        if (o->gen != gen)
            continue;
        uint32_t j = surf_hash(o->key) & nmask;
        while (ns[j].gen == gen)
            j = (j + 1) & nmask;
        ns[j] = *o;
    }
    free(t->slots);
    t->slots = ns;
    t->mask = nmask;
    return 0;
}

/* Keeps the load factor under 1/2 so probes stay short. */
static inline int surf_table_reserve(surf_table *t, uint32_t gen)
{
    if (t->slots && (uint64_t)(t->count + 1) * 2 <= (uint64_t)t->mask + 1)
        return 0;
    return surf_table_grow(t, gen);
}

/* Finds key; if absent returns the empty slot where it belongs (*found = 0), which the caller
   may claim with surf_table_claim. Needs a prior surf_table_reserve when claiming. */
static inline surf_slot *surf_table_find(const surf_table *t, uint32_t gen, uint64_t key,
                                         int *found)
{
    uint32_t i = surf_hash(key) & t->mask;
    for (;;) {
        surf_slot *sl = &t->slots[i];
        if (sl->gen != gen) {
            *found = 0;
            return sl;
        }
        if (sl->key == key) {
            *found = 1;
            return sl;
        }
        i = (i + 1) & t->mask;
    }
}

static inline void surf_table_claim(surf_table *t, surf_slot *sl, uint32_t gen, uint64_t key,
                                    uint32_t val)
{
    sl->key = key;
    sl->gen = gen;
    sl->val = val;
    t->count++;
}

/* ---- The extractor -------------------------------------------------------------------------- */

#define SURF_EDGES 12 /* the cube's edges */
#define SURF_BRICK_BITS 3
#define SURF_BRICK (1 << SURF_BRICK_BITS)            /* lattice corners per brick edge */
#define SURF_BRICK_CORNERS (SURF_BRICK * SURF_BRICK * SURF_BRICK)
#define SURF_BRICK_MASK (SURF_BRICK - 1)
/* Bricks one group may fill: max_cells / SURF_CELLS_PER_BRICK + SURF_MIN_BRICKS (31 KB each,
   about 130 MB at the default cap); a real surface passes through hundreds of cells of each
   brick it touches. */
#define SURF_CELLS_PER_BRICK 256
#define SURF_MIN_BRICKS 64

/* What a brick holds per corner (in blocks of four corners along x, each channel one vector):
   the field and its analytic gradient, and the same of the temperature-weighted field (whose
   ratio to the field is the surface's temperature). */
enum { SURF_F, SURF_GX, SURF_GY, SURF_GZ, SURF_T, SURF_TX, SURF_TY, SURF_TZ, SURF_FIELDS };

/* A dense SURF_BRICK^3 block of lattice corners, filled in one pass over the balls near it
   the first time anything of the group touches it; corner (i, j, k) lives in the brick of
   (i, j, k) >> SURF_BRICK_BITS, and so do the cell whose lowest corner it is and the output
   vertices on the edges leaving it towards +x, +y, +z. */
typedef struct surf_brick {
    float v[SURF_BRICK_CORNERS / 4][SURF_FIELDS][4]; /* blocks of 4 corners along x */
    uint32_t vid[SURF_BRICK_CORNERS][3]; /* vertex on the edge towards +x, +y, +z */
    uint64_t visited[SURF_BRICK_CORNERS / 64]; /* cells (by lowest corner) already queued */
    int32_t i0, j0, k0;                  /* lowest corner */
} surf_brick;

/* Channel c of corner l of brick b. */
static inline float *surf_val(surf_brick *b, int c, uint32_t l)
{
    return &b->v[l >> 2][c][l & 3];
}

/* One lattice corner: its brick and index there. */
typedef struct surf_ref {
    surf_brick *b;
    uint32_t l;
} surf_ref;

/* Blending across calls: at most this many merges and splits under way at once (more wait
   for none: they are drawn at once), and how blobs are recognised from one call to the next. */
#define SURF_MAX_FADES 16
#define SURF_MATCH_PROBE 8       /* balls of a blob looked up to find where it went or came from */
#define SURF_MATCH_MIN_TOL 0.005f /* cm: keeps grid keys within LATTICE_HALF */

/* A ball of the call, by position in a flat list over all groups. */
typedef struct surf_flat {
    const lava_ball *ball;
    uint32_t group;
} surf_flat;

/* A merge (`small` joined `big`) or split (`small` left `big`) being blended since `start`;
   a merge follows the joined balls (their positions at the last call) inside `big`. */
typedef struct surf_fade {
    int merge;
    uint32_t big, small;
    double start;
    lava_ball *part;
    uint32_t part_count;
} surf_fade;

struct lava_surface {
    surf_table bricks;  /* brick key -> index into brick[] */
    uint32_t gen;

    surf_brick **brick; /* kept across calls; the first brick_used belong to this group */
    uint32_t brick_used, brick_alloc, brick_slots, brick_limit;
    uint64_t last_key;  /* the brick the previous corner lookup found */
    surf_brick *last;

    /* Current group's balls, sorted by bucket, structure of arrays. */
    float *bx, *by, *bz, *br2, *binv, *bt;
    lava_ball *tmp;
    uint32_t *tmp_bucket;
    uint32_t ball_cap, ball_count;
    uint32_t *bucket_start; /* nb + 1 prefix sums */
    uint32_t bucket_cap;
    int nx, ny, nz;
    float ox, oy, oz, inv_bs, bs, rmax;
    float lo[3], hi[3]; /* bounding box of the group's centres */

    int32_t *stack;     /* cells to visit, 3 ints each */
    float *sag;         /* per vertex of the group: summed chord sag, edges counted */
    size_t sag_cap;
    size_t stack_cap, stack_len;

    /* Per call. */
    float h, level;
    float inv_edge2[8]; /* 1 / |edge|^2 by direction bits */
    int j_min, j_max; /* visible cell rows */
    uint32_t max_triangles;
    uint64_t max_cells;
    int stop;
    lava_geometry *out;
    lava_surface_report rep;

    /* Blending across calls (options.blend_time): the last call's groups, the fades under
       way, and this call's composed groups. */
    surf_fade fade[SURF_MAX_FADES];
    uint32_t fade_count;
    int have_prev;
    double prev_time;
    lava_ball *prev_balls;
    surf_flat *prev_flat, *flat;
    size_t prev_ball_cap, prev_flat_cap, flat_cap;
    uint32_t prev_ball_count, prev_count;
    uint32_t *prev_id, *prev_first, *prev_n, *prev_sorted, *cur_sorted, *cur_ids;
    size_t prev_group_cap, prev_sorted_cap, cur_sorted_cap, cur_ids_cap;
    surf_table grid;
    uint32_t grid_gen;
    uint32_t *grid_next;
    size_t grid_next_cap;
    float grid_inv;
    uint8_t *taken;
    size_t taken_cap;
    lava_metaball_group *mix_groups;
    float *mix_weights;
    size_t *mix_at;
    size_t mix_cap, mix_at_cap, mix_ball_cap, mix_ball_count;
    uint32_t mix_count;
    lava_ball *mix_balls;

    /* Cube tables built once at create: the edges (lowest corner, direction bit), and each
       face's corners and edges in order counter-clockwise seen from outside the cube, with
       the face's two axes (its corners' order in lattice terms, the same from either cell). */
    uint8_t edge_a[SURF_EDGES], edge_dir[SURF_EDGES];
    uint8_t face_corner[6][4], face_edge[6][4];
    uint8_t edge_faces[SURF_EDGES]; /* bit f set when the edge lies on face f */
};

static float surf_dot(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static int surf_edge_id(const lava_surface *s, int c0, int c1)
{
    int lo = c0 & c1, d = c0 ^ c1;
    for (int q = 0; q < SURF_EDGES; q++)
        if (s->edge_a[q] == lo && s->edge_dir[q] == d)
            return q;
    return -1;
}

/* Marching cubes without case tables: a cell's surface is the set of closed cycles that its
   faces' segments form (each segment joins two crossing edges of one face), so all a table
   needs is each face's corners in order. Face f = 2 * axis + side; seen from outside the
   cube, its corners go counter-clockwise (about +axis on side 1, -axis on side 0). */
static void surf_build_tables(lava_surface *s)
{
    int n = 0;
    for (int d = 1; d < 8; d <<= 1)
        for (int a = 0; a < 8; a++)
            if ((a & d) == 0) {
                s->edge_a[n] = (uint8_t)a;
                s->edge_dir[n] = (uint8_t)d;
                n++;
            }
    memset(s->edge_faces, 0, sizeof s->edge_faces);
    for (int f = 0; f < 6; f++) {
        int ax = f >> 1, side = f & 1;
        int b = (ax + 1) % 3, c = (ax + 2) % 3;
        static const int bc[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}}; /* about +axis */
        for (int i = 0; i < 4; i++) {
            int k = side ? i : (4 - i) & 3;
            s->face_corner[f][i] =
                (uint8_t)(side << ax | bc[k][0] << b | bc[k][1] << c);
        }
        for (int i = 0; i < 4; i++) {
            int e = surf_edge_id(s, s->face_corner[f][i], s->face_corner[f][(i + 1) & 3]);
            s->face_edge[f][i] = (uint8_t)e;
            s->edge_faces[e] |= (uint8_t)(1 << f);
        }
    }
}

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
    surf_build_tables(s);
    return s;
}

void lava_surface_destroy(lava_surface *s)
{
    if (!s)
        return;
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
    free(s->tmp);
    free(s->tmp_bucket);
    free(s->bucket_start);
    free(s->stack);
    free(s->sag);
    while (s->fade_count)
        free(s->fade[--s->fade_count].part);
    void *blend[] = {s->prev_balls, s->prev_flat, s->flat, s->prev_id, s->prev_first, s->prev_n,
                     s->prev_sorted, s->cur_sorted, s->cur_ids, s->grid.slots, s->grid_next,
                     s->taken, s->mix_groups, s->mix_weights, s->mix_at, s->mix_balls};
    for (size_t i = 0; i < sizeof blend / sizeof blend[0]; i++)
        free(blend[i]);
    free(s);
}

/* Empties the brick table and the bricks for a new group. */
static void surf_new_generation(lava_surface *s)
{
    s->gen++;
    if (s->gen == 0) {
        /* Wrapped after 2^32 groups: stale stamps could collide, so wipe once. */
        if (s->bricks.slots)
            memset(s->bricks.slots, 0, ((size_t)s->bricks.mask + 1) * sizeof *s->bricks.slots);
        s->gen = 1;
    }
    s->bricks.count = 0;
    s->brick_used = 0;
    s->last = NULL;
}

static int surf_ball_ok(const lava_ball *b)
{
    if (!isfinite(b->x) || !isfinite(b->y) || !isfinite(b->z) || !isfinite(b->radius))
        return 0;
    if (b->radius < LAVA_SURFACE_MIN_RADIUS || b->radius > LAVA_SURFACE_MAX_RADIUS)
        return 0;
    return fabsf(b->x) <= LAVA_SURFACE_MAX_COORD && fabsf(b->y) <= LAVA_SURFACE_MAX_COORD &&
           fabsf(b->z) <= LAVA_SURFACE_MAX_COORD;
}

static float surf_temperature(float t)
{
    if (!(t >= 0.0f))
        return 0.0f; /* also NaN */
    return t > 1.0f ? 1.0f : t;
}

static int surf_grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return 0;
    size_t n = *cap ? *cap : 256;
    while (n < need)
        n *= 2;
    void *q = realloc(*p, n * elem);
    if (!q)
        return -1;
    *p = q;
    *cap = n;
    return 0;
}

static int surf_reserve_balls(lava_surface *s, uint32_t n)
{
    if (n <= s->ball_cap)
        return 0;
    uint32_t cap = s->ball_cap ? s->ball_cap : 64;
    while (cap < n)
        cap = cap > UINT32_MAX / 2 ? n : cap * 2;
    float **fs[6] = {&s->bx, &s->by, &s->bz, &s->br2, &s->binv, &s->bt};
    for (int i = 0; i < 6; i++) {
        float *q = realloc(*fs[i], (size_t)cap * sizeof(float));
        if (!q)
            return -1;
        *fs[i] = q;
    }
    lava_ball *t = realloc(s->tmp, (size_t)cap * sizeof *t);
    if (!t)
        return -1;
    s->tmp = t;
    uint32_t *tb = realloc(s->tmp_bucket, (size_t)cap * sizeof *tb);
    if (!tb)
        return -1;
    s->tmp_bucket = tb;
    s->ball_cap = cap;
    return 0;
}

/* Filters the group's balls and sorts the usable ones into a uniform bucket grid (bucket = the
   largest support radius, dimensions capped linear in the ball count) by counting sort.
   Returns the number of usable balls, or -1 when out of memory. */
static int64_t surf_load_group(lava_surface *s, const lava_metaball_group *g, double y_lo,
                               double y_hi, float *centroid, uint32_t *bad)
{
    *bad = 0;
    if (surf_reserve_balls(s, g->ball_count) != 0)
        return -1;
    uint32_t n = 0;
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double sum[3] = {0, 0, 0};
    float rmax = 0.0f;
    for (uint32_t i = 0; i < g->ball_count; i++) {
        const lava_ball *b = &g->balls[i];
        if (!surf_ball_ok(b)) {
            (*bad)++;
            continue;
        }
        if ((double)b->y + b->radius < y_lo || (double)b->y - b->radius > y_hi)
            continue; /* cannot reach a visible cell */
        lava_ball *t = &s->tmp[n++];
        *t = *b;
        t->temperature = surf_temperature(b->temperature);
        const float c[3] = {b->x, b->y, b->z};
        for (int k = 0; k < 3; k++) {
            lo[k] = c[k] < lo[k] ? c[k] : lo[k];
            hi[k] = c[k] > hi[k] ? c[k] : hi[k];
            sum[k] += c[k];
        }
        rmax = b->radius > rmax ? b->radius : rmax;
    }
    s->ball_count = n;
    if (n == 0)
        return 0;
    for (int k = 0; k < 3; k++)
        centroid[k] = (float)(sum[k] / n);

    float bs = rmax;
    uint64_t limit = 8ull * n + 64;
    int dim[3];
    for (;;) {
        double total = 1.0; /* in double: three spans of up to ~10^6 buckets overflow 64 bits */
        for (int k = 0; k < 3; k++)
            total *= floor((double)(hi[k] - lo[k]) / bs) + 1.0;
        if (total <= (double)limit) {
            for (int k = 0; k < 3; k++)
                dim[k] = (int)((hi[k] - lo[k]) / bs) + 1;
            break;
        }
        bs *= 1.25f; /* sparse group: coarser buckets keep the grid linear in n */
    }
    size_t nb = (size_t)dim[0] * dim[1] * dim[2];
    if (nb + 1 > s->bucket_cap) {
        size_t cap = s->bucket_cap;
        void *p = s->bucket_start;
        if (surf_grow(&p, &cap, nb + 1, sizeof(uint32_t)) != 0)
            return -1;
        s->bucket_start = p;
        s->bucket_cap = (uint32_t)cap;
    }
    s->nx = dim[0];
    s->ny = dim[1];
    s->nz = dim[2];
    s->ox = lo[0];
    s->oy = lo[1];
    s->oz = lo[2];
    s->bs = bs;
    s->inv_bs = 1.0f / bs;
    s->rmax = rmax;
    memcpy(s->lo, lo, sizeof lo);
    memcpy(s->hi, hi, sizeof hi);

    uint32_t *start = s->bucket_start;
    memset(start, 0, (nb + 1) * sizeof *start);
    for (uint32_t i = 0; i < n; i++) {
        const lava_ball *b = &s->tmp[i];
        int ix = (int)((b->x - lo[0]) * s->inv_bs), iy = (int)((b->y - lo[1]) * s->inv_bs),
            iz = (int)((b->z - lo[2]) * s->inv_bs);
        ix = ix < 0 ? 0 : ix >= dim[0] ? dim[0] - 1 : ix;
        iy = iy < 0 ? 0 : iy >= dim[1] ? dim[1] - 1 : iy;
        iz = iz < 0 ? 0 : iz >= dim[2] ? dim[2] - 1 : iz;
        uint32_t bucket = (uint32_t)(((size_t)ix * dim[1] + iy) * dim[2] + iz);
        s->tmp_bucket[i] = bucket;
        start[bucket + 1]++;
    }
    for (size_t b = 0; b < nb; b++)
        start[b + 1] += start[b];
    /* Scatter, using start[] as running cursors, then shift them back. */
    for (uint32_t i = 0; i < n; i++) {
        const lava_ball *b = &s->tmp[i];
        uint32_t j = start[s->tmp_bucket[i]]++;
        s->bx[j] = b->x;
        s->by[j] = b->y;
        s->bz[j] = b->z;
        s->br2[j] = b->radius * b->radius;
        s->binv[j] = 1.0f / s->br2[j];
        s->bt[j] = b->temperature;
    }
    for (size_t b = nb; b > 0; b--)
        start[b] = start[b - 1];
    start[0] = 0;
    return n;
}

/* Bucket indices [lo, hi] along one axis that the interval [a - r, b + r] touches; 0 if none. */
static inline int surf_range(float a, float b, float o, float r, float inv, int n, int *lo,
                             int *hi)
{
    float u = (a - r - o) * inv, v = (b + r - o) * inv;
    if (!(v >= 0.0f) || !(u < (float)n))
        return 0;
    *lo = u <= 0.0f ? 0 : (int)u; /* truncation is floor here: both are clamped >= 0 */
    *hi = v >= (float)(n - 1) ? n - 1 : (int)v;
    return 1;
}

/* Calls body with i0, i1 set to every z-run of sorted balls whose bucket column reaches within
   rmax of the box [lo, hi] (a point when lo == hi). */
#define SURF_FOR_RUNS(s, lo, hi, i0, i1, ...)                                                  \
    do {                                                                                       \
        int x0_, x1_, y0_, y1_, z0_, z1_;                                                      \
        float r_ = (s)->rmax;                                                                  \
        if (!surf_range((lo)[0], (hi)[0], (s)->ox, r_, (s)->inv_bs, (s)->nx, &x0_, &x1_) ||    \
            !surf_range((lo)[1], (hi)[1], (s)->oy, r_, (s)->inv_bs, (s)->ny, &y0_, &y1_) ||    \
            !surf_range((lo)[2], (hi)[2], (s)->oz, r_, (s)->inv_bs, (s)->nz, &z0_, &z1_))      \
            break;                                                                             \
        float rr_ = r_ * r_;                                                                   \
        for (int ix_ = x0_; ix_ <= x1_; ix_++) {                                               \
            float dx_ = surf_gap((lo)[0], (hi)[0], (s)->ox + ix_ * (s)->bs, (s)->bs);          \
            for (int iy_ = y0_; iy_ <= y1_; iy_++) {                                           \
                float dy_ = surf_gap((lo)[1], (hi)[1], (s)->oy + iy_ * (s)->bs, (s)->bs);      \
                float dd_ = dx_ * dx_ + dy_ * dy_;                                             \
                if (dd_ >= rr_)                                                                \
                    continue; /* this column lies beyond every support */                      \
                int za_, zb_; /* the part of the column within reach */                        \
                if (!surf_range((lo)[2], (hi)[2], (s)->oz, sqrtf(rr_ - dd_), (s)->inv_bs,       \
                                (s)->nz, &za_, &zb_))                                          \
                    continue;                                                                  \
                za_ = za_ < z0_ ? z0_ : za_;                                                   \
                zb_ = zb_ > z1_ ? z1_ : zb_;                                                   \
                size_t row_ = ((size_t)ix_ * (s)->ny + iy_) * (s)->nz;                         \
                uint32_t i0 = (s)->bucket_start[row_ + za_];                                   \
                uint32_t i1 = (s)->bucket_start[row_ + zb_ + 1];                               \
                __VA_ARGS__                                                                    \
            }                                                                                  \
        }                                                                                      \
    } while (0)

/* Distance between the intervals [lo, hi] and [c, c + w] (0 when they overlap). */
static inline float surf_gap(float lo, float hi, float c, float w)
{
    float d = c - hi > lo - (c + w) ? c - hi : lo - (c + w);
    return d > 0.0f ? d : 0.0f;
}

static void surf_fail_oom(lava_surface *s)
{
    s->rep.flags |= LAVA_SURFACE_OUT_OF_MEMORY;
    s->stop = 1;
}

/* The corner rows i0..i1 that a ball at c with reach r covers along one axis: ceil and floor
   by truncation in double (exact here: |c|, r and 1/h keep the quotient far below 2^31),
   cheaper than ceilf/floorf without SSE4.1. */
static inline int surf_span_lo(float c, float r, float inv_h, int i0)
{
    double u = (double)((c - r) * inv_h);
    int t = (int)u;
    t += (double)t < u;
    return t > i0 ? t : i0;
}

static inline int surf_span_hi(float c, float r, float inv_h, int i1)
{
    double u = (double)((c + r) * inv_h);
    int t = (int)u;
    t -= (double)t > u;
    return t < i1 ? t : i1;
}

/* A ball's share along one brick row of corners (dx = corner x - ball x per lane, dy and dz
   fixed): the kernel a^3 with a = 1 - d^2/R^2 where positive, its gradient -6/R^2 a^2 (p - c),
   and both times the ball's temperature tb, added to the row's SURF_FIELDS arrays at `at`.
   Lanes outside the support get a <= 0 and add nothing, so whole rows need no bounds. */
#if (defined(__GNUC__) || defined(__clang__)) && !defined(LAVA_SURFACE_SCALAR)
#define SURF_LANES 4
typedef float surf_v4 __attribute__((vector_size(16)));
typedef int32_t surf_i4 __attribute__((vector_size(16)));

static inline surf_v4 surf_ld(const float *p)
{
    surf_v4 v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline void surf_add(float *p, surf_v4 d)
{
    surf_v4 v = surf_ld(p) + d;
    memcpy(p, &v, sizeof v);
}

static inline void surf_row_add(surf_brick *b, uint32_t at, const float *xs, float cx,
                                float dy, float dz, float dyz2, float inv, float tb)
{
    const surf_v4 zero = {0.0f, 0.0f, 0.0f, 0.0f};
    surf_v4 dx = surf_ld(xs) - cx;
    surf_v4 a = 1.0f - (dx * dx + dyz2) * inv;
    a = (surf_v4)((surf_i4)a & (a > zero));
    surf_v4 a2 = a * a, k = a2 * a, w = (-6.0f * inv) * a2;
    surf_v4 gx = w * dx, gy = w * dy, gz = w * dz;
    surf_add(b->v[at >> 2][SURF_F], k);
    surf_add(b->v[at >> 2][SURF_GX], gx);
    surf_add(b->v[at >> 2][SURF_GY], gy);
    surf_add(b->v[at >> 2][SURF_GZ], gz);
    surf_add(b->v[at >> 2][SURF_T], k * tb);
    surf_add(b->v[at >> 2][SURF_TX], gx * tb);
    surf_add(b->v[at >> 2][SURF_TY], gy * tb);
    surf_add(b->v[at >> 2][SURF_TZ], gz * tb);
}
#else
#define SURF_LANES 1
static inline void surf_row_add(surf_brick *b, uint32_t at, const float *xs, float cx,
                                float dy, float dz, float dyz2, float inv, float tb)
{
    float dx = xs[0] - cx, a = 1.0f - (dx * dx + dyz2) * inv;
    if (!(a > 0.0f))
        return;
    float a2 = a * a, k = a2 * a, w = -6.0f * inv * a2;
    float g[3] = {w * dx, w * dy, w * dz};
    b->v[at >> 2][SURF_F][at & 3] += k;
    b->v[at >> 2][SURF_T][at & 3] += k * tb;
    for (int c = 0; c < 3; c++) {
        b->v[at >> 2][SURF_GX + c][at & 3] += g[c];
        b->v[at >> 2][SURF_TX + c][at & 3] += g[c] * tb;
    }
}
#endif

/* Adds ball m to the corners of brick b (corner box lo..hi, corner x coordinates xs) inside
   its support: rows of the ball's box in y and z, lane blocks of its box in x. */
static inline void surf_splat_ball(const lava_surface *s, surf_brick *b, uint32_t m,
                                   const float lo[3], const float hi[3], const float *xs)
{
    const float h = s->h, inv_h = 1.0f / h;
    const int n = SURF_BRICK - 1;
    const float cx = s->bx[m], cy = s->by[m], cz = s->bz[m], r2 = s->br2[m];
    const float inv = s->binv[m], tb = s->bt[m];
    float gx = surf_gap(lo[0], hi[0], cx, 0.0f), gy = surf_gap(lo[1], hi[1], cy, 0.0f),
          gz = surf_gap(lo[2], hi[2], cz, 0.0f);
    if (!(gx * gx + gy * gy + gz * gz < r2))
        return; /* the support misses the brick */
    const float r = sqrtf(r2);
    int ia = surf_span_lo(cx, r, inv_h, b->i0) - b->i0, ib = surf_span_hi(cx, r, inv_h, b->i0 + n) - b->i0;
    int ja = surf_span_lo(cy, r, inv_h, b->j0), jb = surf_span_hi(cy, r, inv_h, b->j0 + n);
    int ka = surf_span_lo(cz, r, inv_h, b->k0), kb = surf_span_hi(cz, r, inv_h, b->k0 + n);
    int qa = ia / SURF_LANES * SURF_LANES;
    for (int k = ka; k <= kb; k++) {
        float dz = (float)(k * (double)h) - cz, rz = r2 - dz * dz;
        if (!(rz > 0.0f))
            continue;
        for (int j = ja; j <= jb; j++) {
            float dy = (float)(j * (double)h) - cy, ryz = rz - dy * dy;
            if (!(ryz > 0.0f))
                continue;
            uint32_t row = (uint32_t)((k - b->k0) << (2 * SURF_BRICK_BITS) |
                                      (j - b->j0) << SURF_BRICK_BITS);
            float dyz2 = dy * dy + dz * dz;
            for (int q = qa; q <= ib; q += SURF_LANES)
                surf_row_add(b, row + (uint32_t)q, xs + q, cx, dy, dz, dyz2, inv, tb);
        }
    }
}

/* Fills brick b (lowest corner i0, j0, k0) from every ball of the group whose support reaches
   it. Each ball touches only the rows its support covers, so a brick costs what its balls
   cover, not balls x corners. */
static void surf_brick_fill(lava_surface *s, surf_brick *b, int i0, int j0, int k0)
{
    memset(b->v, 0, sizeof b->v);
    memset(b->vid, 0xFF, sizeof b->vid);
    b->i0 = i0;
    b->j0 = j0;
    b->k0 = k0;
    memset(b->visited, 0, sizeof b->visited);
    const double h = s->h;
    const int n = SURF_BRICK - 1;
    float lo[3] = {(float)(i0 * h), (float)(j0 * h), (float)(k0 * h)};
    float hi[3] = {(float)((i0 + n) * h), (float)((j0 + n) * h), (float)((k0 + n) * h)};
    float xs[SURF_BRICK];
    for (int q = 0; q < SURF_BRICK; q++)
        xs[q] = (float)((i0 + q) * h);
    SURF_FOR_RUNS(s, lo, hi, r0, r1, {
        for (uint32_t m = r0; m < r1; m++)
            surf_splat_ball(s, b, m, lo, hi, xs);
    });
    s->rep.field_samples += SURF_BRICK_CORNERS;
}

/* The brick holding lattice corner (i, j, k), filled on first use; NULL when out of memory or
   over the brick cap (then s->stop is set). */
static surf_brick *surf_brick_at(lava_surface *s, int i, int j, int k)
{
    uint32_t ui = (uint32_t)(i + LATTICE_HALF) >> SURF_BRICK_BITS;
    uint32_t uj = (uint32_t)(j + LATTICE_HALF) >> SURF_BRICK_BITS;
    uint32_t uk = (uint32_t)(k + LATTICE_HALF) >> SURF_BRICK_BITS;
    uint64_t key = (uint64_t)ui | (uint64_t)uj << 20 | (uint64_t)uk << 40;
    if (s->last && key == s->last_key)
        return s->last;
    if (surf_table_reserve(&s->bricks, s->gen) != 0) {
        surf_fail_oom(s);
        return NULL;
    }
    int found;
    surf_slot *sl = surf_table_find(&s->bricks, s->gen, key, &found);
    surf_brick *b;
    if (found) {
        b = s->brick[sl->val];
    } else {
        if (s->brick_used >= s->brick_limit) {
            s->rep.flags |= LAVA_SURFACE_CAP_CELLS;
            s->stop = 1;
            return NULL;
        }
        if (s->brick_used == s->brick_slots) {
            void *p = s->brick;
            size_t cap = s->brick_slots;
            if (surf_grow(&p, &cap, (size_t)s->brick_used + 1, sizeof *s->brick) != 0) {
                surf_fail_oom(s);
                return NULL;
            }
            s->brick = p;
            s->brick_slots = (uint32_t)cap;
        }
        if (s->brick_used == s->brick_alloc) {
            surf_brick *nb = malloc(sizeof *nb);
            if (!nb) {
                surf_fail_oom(s);
                return NULL;
            }
            s->brick[s->brick_alloc++] = nb;
        }
        b = s->brick[s->brick_used];
        surf_table_claim(&s->bricks, sl, s->gen, key, s->brick_used++);
        surf_brick_fill(s, b, (int)(ui << SURF_BRICK_BITS) - LATTICE_HALF,
                        (int)(uj << SURF_BRICK_BITS) - LATTICE_HALF,
                        (int)(uk << SURF_BRICK_BITS) - LATTICE_HALF);
    }
    s->last_key = key;
    s->last = b;
    return b;
}

static inline uint32_t surf_local(int i, int j, int k)
{
    return ((uint32_t)(k + LATTICE_HALF) & SURF_BRICK_MASK) << (2 * SURF_BRICK_BITS) |
           ((uint32_t)(j + LATTICE_HALF) & SURF_BRICK_MASK) << SURF_BRICK_BITS |
           ((uint32_t)(i + LATTICE_HALF) & SURF_BRICK_MASK);
}

/* Field sum at one lattice corner; 0 when out of memory (then s->stop is set). */
static float surf_corner(lava_surface *s, int i, int j, int k)
{
    surf_brick *b = surf_brick_at(s, i, j, k);
    return b ? *surf_val(b, SURF_F, surf_local(i, j, k)) : 0.0f;
}

/* The eight corners of the cell with local lowest corner l in brick b (corner c = x | y << 1 |
   z << 2) and its inside mask (bit c set when corner c is inside), or -1 when out of
   memory. */
static int surf_cell_corners(lava_surface *s, surf_brick *b, uint32_t l, surf_ref pc[8])
{
    uint32_t li = l & SURF_BRICK_MASK, lj = (l >> SURF_BRICK_BITS) & SURF_BRICK_MASK,
             lk = l >> (2 * SURF_BRICK_BITS);
    if (li < SURF_BRICK_MASK && lj < SURF_BRICK_MASK && lk < SURF_BRICK_MASK) {
        for (int c = 0; c < 8; c++) {
            pc[c].b = b;
            pc[c].l = l + (uint32_t)((c & 1) + ((c >> 1) & 1) * SURF_BRICK +
                                     (c >> 2) * SURF_BRICK * SURF_BRICK);
        }
    } else {
        /* On the brick's far faces: some corners are the neighbours'. */
        int ci = b->i0 + (int)li, cj = b->j0 + (int)lj, ck = b->k0 + (int)lk;
        for (int c = 0; c < 8; c++) {
            int i = ci + (c & 1), j = cj + ((c >> 1) & 1), k = ck + (c >> 2);
            pc[c].b = surf_brick_at(s, i, j, k);
            if (!pc[c].b)
                return -1;
            pc[c].l = surf_local(i, j, k);
        }
    }
    int mask = 0;
    for (int c = 0; c < 8; c++)
        if (*surf_val(pc[c].b, SURF_F, pc[c].l) > s->level)
            mask |= 1 << c;
    return mask;
}

/* The welded vertex on edge e of a cell, created on first use. Along the edge the field is
   known at both ends with its slope (the gradient along the edge), so the cubic Hermite
   through those four values, a close fit to the smooth kernel sum, places the vertex at its
   root without sampling the balls again (safeguarded Newton inside the sign-change bracket).
   The normal is the analytic gradient: along the edge the fit's slope, across it the corners'
   gradients interpolated; the temperature is the temperature-weighted field's own fit over
   the field. */
static uint32_t surf_edge_vertex(lava_surface *s, int e, const surf_ref pc[8])
{
    int a = s->edge_a[e], d = s->edge_dir[e], b = a | d;
    uint32_t *slot = &pc[a].b->vid[pc[a].l][d >> 1];
    if (*slot != UINT32_MAX)
        return *slot;

    const float *A[SURF_FIELDS], *B[SURF_FIELDS];
    for (int c = 0; c < SURF_FIELDS; c++) {
        A[c] = surf_val(pc[a].b, c, pc[a].l);
        B[c] = surf_val(pc[b].b, c, pc[b].l);
    }
    const surf_brick *ba = pc[a].b;
    uint32_t la = pc[a].l;
    float h = s->h;
    int i = ba->i0 + (int)(la & SURF_BRICK_MASK);
    int j = ba->j0 + (int)((la >> SURF_BRICK_BITS) & SURF_BRICK_MASK);
    int k = ba->k0 + (int)(la >> (2 * SURF_BRICK_BITS));
    float p[3] = {(float)(i * (double)h), (float)(j * (double)h), (float)(k * (double)h)};
    float dv[3] = {(d & 1) ? h : 0.0f, (d & 2) ? h : 0.0f, (d & 4) ? h : 0.0f};
    float ya = *A[SURF_F] - s->level, yb = *B[SURF_F] - s->level;
    float sa = *A[SURF_GX] * dv[0] + *A[SURF_GY] * dv[1] + *A[SURF_GZ] * dv[2];
    float sb = *B[SURF_GX] * dv[0] + *B[SURF_GY] * dv[1] + *B[SURF_GZ] * dv[2];
    /* q(t) = ya + sa t + c2 t^2 + c3 t^3 with q(1) = yb, q'(1) = sb. */
    float c2 = 3.0f * (yb - ya) - 2.0f * sa - sb, c3 = 2.0f * (ya - yb) + sa + sb;
    float lo = 0.0f, hi = 1.0f, ylo = ya;
    float t = ya / (ya - yb);
    if (!(t >= 0.0f && t <= 1.0f))
        t = 0.5f;
    for (int step = 0; step < 2; step++) {
        float q = ya + t * (sa + t * (c2 + t * c3));
        if (q == 0.0f)
            break;
        if ((q > 0.0f) == (ylo > 0.0f)) {
            lo = t;
            ylo = q;
        } else {
            hi = t;
        }
        float dq = sa + t * (2.0f * c2 + 3.0f * t * c3);
        float tn = t - q / dq;
        t = (tn > lo && tn < hi) ? tn : 0.5f * (lo + hi); /* Newton, or bisect when it leaves */
    }
    float x[3], g[3], u = 1.0f - t;
    for (int c = 0; c < 3; c++) {
        x[c] = p[c] + t * dv[c];
        g[c] = u * *A[SURF_GX + c] + t * *B[SURF_GX + c];
    }
    float slope = sa + t * (2.0f * c2 + 3.0f * t * c3);
    float fix = (slope - surf_dot(g, dv)) * s->inv_edge2[d];
    for (int c = 0; c < 3; c++)
        g[c] += fix * dv[c];
    float ua = *A[SURF_TX] * dv[0] + *A[SURF_TY] * dv[1] + *A[SURF_TZ] * dv[2];
    float ub = *B[SURF_TX] * dv[0] + *B[SURF_TY] * dv[1] + *B[SURF_TZ] * dv[2];
    float ta = *A[SURF_T], tb = *B[SURF_T];
    float e2 = 3.0f * (tb - ta) - 2.0f * ua - ub, e3 = 2.0f * (ta - tb) + ua + ub;
    float tsum = ta + t * (ua + t * (e2 + t * e3));
    float f = s->level + ya + t * (sa + t * (c2 + t * c3));
    float n[3] = {-g[0], -g[1], -g[2]};
    float len = sqrtf(surf_dot(n, n));
    if (!(len > 1e-20f) || !isfinite(len)) {
        /* Flat field (a saddle exactly on the lattice): fall back to the edge, inside to out. */
        float sgn = ya > 0.0f ? 1.0f : -1.0f;
        for (int c = 0; c < 3; c++)
            n[c] = sgn * dv[c];
        len = h * sqrtf((float)((d & 1) + ((d >> 1) & 1) + ((d >> 2) & 1)));
    }
    float inv = 1.0f / len;
    n[0] *= inv;
    n[1] *= inv;
    n[2] *= inv;
    float temp = f > 0.0f ? surf_temperature(tsum / f) : 0.0f;
    uint32_t idx = lava_geometry_push_vertex(s->out, x, n, temp);
    *slot = idx;
    s->rep.vertices++;
    return idx;
}

/* Emits the triangles of one cell (marching cubes). On each face the surface runs from a
   crossing entering the inside (going counter-clockwise seen from outside the cube) to the
   next one leaving it, so following these segments from face to face walks each cycle
   counter-clockwise seen from outside the surface. A face with its inside corners on one
   diagonal is decided by the bilinear saddle (asymptotic decider) from its four values
   alone, taken in the face's lattice order, so both cells that share the face split it
   alike and the meshes stay closed. Each cycle is fanned from a vertex none of whose
   diagonals joins two crossings of one face (such a diagonal could be the neighbour's too),
   or, when it has none, from a vertex added at its centre. */
static void surf_polygonise(lava_surface *s, int mask, const surf_ref pc[8])
{
    if (mask == 0 || mask == 0xFF)
        return;
    int next[SURF_EDGES];
    for (int e = 0; e < SURF_EDGES; e++)
        next[e] = -1;
    int crossings = 0;
    for (int f = 0; f < 6; f++) {
        const uint8_t *c = s->face_corner[f], *fe = s->face_edge[f];
        int in[4];
        for (int i = 0; i < 4; i++)
            in[i] = (mask >> c[i]) & 1;
        int m = in[0] | in[1] << 1 | in[2] << 2 | in[3] << 3;
        if (m == 0 || m == 15)
            continue;
        int join_in = 0; /* ambiguous face whose inside corners are joined across it */
        if (m == 5 || m == 10) {
            /* Face corners by lattice order: (0,0) and (1,1) are one diagonal. */
            double v[4];
            for (int i = 0; i < 4; i++)
                v[i] = *surf_val(pc[c[i]].b, SURF_F, pc[c[i]].l);
            int side = f & 1;
            /* index of lattice (0,0), (1,0), (1,1), (0,1) in c[] */
            int q0 = 0, q1 = side ? 1 : 3, q2 = 2, q3 = side ? 3 : 1;
            double num = v[q0] * v[q2] - v[q1] * v[q3];
            double den = (v[q0] + v[q2]) - (v[q1] + v[q3]);
            double saddle = num / den;
            join_in = saddle > (double)s->level;
        }
        for (int i = 0; i < 4; i++) {
            if (in[i] || !in[(i + 1) & 3])
                continue; /* edge i enters the inside (corner i out, corner i+1 in) */
            int j;
            if (join_in) {
                j = (i + 3) & 3;
            } else {
                j = (i + 1) & 3;
                while (!(in[j] && !in[(j + 1) & 3]))
                    j = (j + 1) & 3;
            }
            next[fe[i]] = fe[j];
            crossings++;
        }
    }
    if (crossings == 0)
        return;
    if (s->rep.triangles + (uint32_t)crossings > s->max_triangles) {
        s->rep.flags |= LAVA_SURFACE_CAP_TRIANGLES; /* crossings bounds the triangles */
        s->stop = 1;
        return;
    }
    /* A cycle has at least 3 crossings, so at most crossings / 3 cycles get a centre vertex. */
    if (lava_geometry_reserve(s->out, (uint32_t)(crossings + crossings / 3),
                              3u * (uint32_t)crossings) != 0) {
        surf_fail_oom(s);
        return;
    }
    uint32_t vid[SURF_EDGES];
    for (int e = 0; e < SURF_EDGES; e++)
        vid[e] = UINT32_MAX;
    int done = 0;
    for (int e0 = 0; e0 < SURF_EDGES; e0++) {
        if (next[e0] < 0 || (done >> e0) & 1)
            continue;
        int cyc[SURF_EDGES], n = 0;
        for (int e = e0; !((done >> e) & 1); e = next[e]) {
            done |= 1 << e;
            cyc[n++] = e;
        }
        for (int k = 0; k < n; k++)
            if (vid[cyc[k]] == UINT32_MAX)
                vid[cyc[k]] = surf_edge_vertex(s, cyc[k], pc);
        /* The fan whose diagonals stray least from the surface: a chord u-v sags from it by
           about (n_v - n_u).(v - u) / 8. */
        int apex = 0;
        float best = INFINITY;
        for (int a = 0; a < n && n > 3; a++) {
            int ok = 1;
            float cost = 0.0f;
            const lava_vertex *va = &s->out->vertices[vid[cyc[a]]];
            for (int k = 2; k < n - 1 && ok; k++) {
                int e = cyc[(a + k) % n];
                ok = !(s->edge_faces[cyc[a]] & s->edge_faces[e]);
                const lava_vertex *vb = &s->out->vertices[vid[e]];
                float sag = 0.0f;
                for (int c = 0; c < 3; c++)
                    sag += (vb->normal[c] - va->normal[c]) * (vb->position[c] - va->position[c]);
                cost += fabsf(sag);
            }
            if (ok && cost < best) {
                best = cost;
                apex = a;
            }
        }
        if (n > 3 && best == INFINITY) {
            /* No vertex of this cycle (9 to 12 crossings around a saddle) fans without a
               diagonal that the neighbouring cell could draw too: fan it from a vertex of
               its own at the cycle's centre instead, whose spokes no other cell shares. */
            float p[3] = {0.0f, 0.0f, 0.0f}, nrm[3] = {0.0f, 0.0f, 0.0f}, temp = 0.0f;
            for (int k = 0; k < n; k++) {
                const lava_vertex *v = &s->out->vertices[vid[cyc[k]]];
                for (int c = 0; c < 3; c++) {
                    p[c] += v->position[c] / (float)n;
                    nrm[c] += v->normal[c];
                }
                temp += v->temperature / (float)n;
            }
            float len = sqrtf(surf_dot(nrm, nrm));
            if (len > 1e-20f && isfinite(len))
                for (int c = 0; c < 3; c++)
                    nrm[c] /= len;
            else
                memcpy(nrm, s->out->vertices[vid[cyc[0]]].normal, sizeof nrm);
            uint32_t centre = lava_geometry_push_vertex(s->out, p, nrm, temp);
            s->rep.vertices++;
            for (int k = 0; k < n; k++)
                lava_geometry_push_triangle(s->out, centre, vid[cyc[k]], vid[cyc[(k + 1) % n]]);
            s->rep.triangles += (uint32_t)n;
            continue;
        }
        for (int k = 1; k + 1 < n; k++)
            lava_geometry_push_triangle(s->out, vid[cyc[apex]], vid[cyc[(apex + k) % n]],
                                        vid[cyc[(apex + k + 1) % n]]);
        s->rep.triangles += (uint32_t)(n - 2);
    }
}

/* Whether cell (i, j, k) was queued before; marks it when `mark`. -1 when out of memory. */
static int surf_visit(lava_surface *s, int i, int j, int k, int mark)
{
    surf_brick *b = surf_brick_at(s, i, j, k);
    if (!b)
        return -1;
    uint32_t l = surf_local(i, j, k);
    uint64_t bit = 1ull << (l & 63);
    int seen = (b->visited[l >> 6] & bit) != 0;
    if (mark)
        b->visited[l >> 6] |= bit;
    return seen;
}

/* Marks a cell visited and queues it, unless it is already visited, hidden or over the cap. */
static void surf_push(lava_surface *s, int i, int j, int k)
{
    if (j < s->j_min || j > s->j_max)
        return;
    if (s->rep.cells_visited >= s->max_cells) {
        if (surf_visit(s, i, j, k, 0) == 0) {
            s->rep.flags |= LAVA_SURFACE_CAP_CELLS;
            s->stop = 1;
        }
        return;
    }
    void *st = s->stack;
    if (surf_grow(&st, &s->stack_cap, (s->stack_len + 1) * 3, sizeof(int32_t)) != 0) {
        surf_fail_oom(s);
        return;
    }
    s->stack = st;
    if (surf_visit(s, i, j, k, 1) != 0)
        return; /* seen before, or out of memory */
    int32_t *c = &s->stack[s->stack_len * 3];
    c[0] = i;
    c[1] = j;
    c[2] = k;
    s->stack_len++;
    s->rep.cells_visited++;
}

/* Follows the surface from a seed cell over every cell it passes through: the mesh can only
   cross into a neighbour through a shared face whose corners are mixed. */
static void surf_flood(lava_surface *s, int i, int j, int k)
{
    static const int face_bits[6] = {0x55, 0xAA, 0x33, 0xCC, 0x0F, 0xF0};
    static const int face_off[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0},
                                       {0, 1, 0},  {0, 0, -1}, {0, 0, 1}};
    s->stack_len = 0;
    surf_push(s, i, j, k);
    while (s->stack_len > 0 && !s->stop) {
        s->stack_len--;
        const int32_t *c = &s->stack[s->stack_len * 3];
        int ci = c[0], cj = c[1], ck = c[2];
        surf_brick *b = surf_brick_at(s, ci, cj, ck);
        surf_ref pc[8];
        int mask = b ? surf_cell_corners(s, b, surf_local(ci, cj, ck), pc) : -1;
        if (mask < 0)
            return;
        surf_polygonise(s, mask, pc);
        for (int f = 0; f < 6 && !s->stop; f++) {
            int m = mask & face_bits[f];
            if (m != 0 && m != face_bits[f])
                surf_push(s, ci + face_off[f][0], cj + face_off[f][1], ck + face_off[f][2]);
        }
    }
}

/* Steps from the lattice corner nearest a ball's centre along one axis, one corner at a time,
   until the field crosses the threshold (the first crossing bounds the inside region around
   the centre); the four cells around that edge all hold the surface, and the flood starts
   from a visible one unless the surface there was already followed. */
static void surf_seed(lava_surface *s, uint32_t bi, float extent)
{
    float c[3] = {s->bx[bi], s->by[bi], s->bz[bi]};
    /* Towards the nearest face of the group's box: the surface is usually nearest that way
       (a flat pool is left through its top, not across its width), so walks stay short. */
    int axis = 0, dir = 1;
    float best = INFINITY;
    for (int a = 0; a < 3; a++) {
        float dlo = c[a] - s->lo[a], dhi = s->hi[a] - c[a];
        if (dlo < best) {
            best = dlo;
            axis = a;
            dir = -1;
        }
        if (dhi < best) {
            best = dhi;
            axis = a;
            dir = 1;
        }
    }
    int p[3];
    for (int a = 0; a < 3; a++)
        p[a] = (int)floor((double)c[a] / s->h + 0.5);
    int hidden = p[1] < s->j_min || p[1] > s->j_max + 1;
    if (hidden) {
        axis = 1; /* centre out of view: walk towards the visible rows */
        dir = p[1] < s->j_min ? 1 : -1;
    }
    float f = surf_corner(s, p[0], p[1], p[2]);
    int inside = f > s->level;
    int max_steps = (int)((extent + 2.0f * s->rmax) / s->h) + 2;
    if (!inside) {
        /* Centre outside (a faint ball, or one at a thin spot): look inwards, within reach. */
        if (!hidden)
            dir = -dir;
        max_steps = (int)(s->rmax / s->h) + 2;
    }
    for (int step = 0; step < max_steps && !s->stop; step++) {
        if (s->rep.cells_visited >= s->max_cells) {
            s->rep.flags |= LAVA_SURFACE_CAP_CELLS;
            s->stop = 1;
            return;
        }
        s->rep.cells_visited++; /* a walk step costs about what a cell does */
        int q[3] = {p[0], p[1], p[2]};
        q[axis] += dir;
        float fq = surf_corner(s, q[0], q[1], q[2]);
        if ((fq > s->level) != inside) {
            /* Edge p-q crosses: the cells around it have lowest corners lo - {0,1}^2 in the
               two other axes. */
            int lo[3] = {p[0], p[1], p[2]};
            if (dir < 0)
                lo[axis] = q[axis];
            for (int v = 0; v < 4; v++) {
                int cell[3] = {lo[0], lo[1], lo[2]};
                int bit = 0;
                for (int a = 0; a < 3; a++)
                    if (a != axis)
                        cell[a] -= (v >> bit++) & 1;
                if (cell[1] < s->j_min || cell[1] > s->j_max)
                    continue;
                if (surf_visit(s, cell[0], cell[1], cell[2], 0) == 0)
                    surf_flood(s, cell[0], cell[1], cell[2]);
                return; /* one visible cell is enough: the flood reaches the others */
            }
            return;
        }
        p[axis] = q[axis];
    }
}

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

static void surf_fade_drop(lava_surface *s, uint32_t i)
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
    s->mix_at[s->mix_count] = direct ? SIZE_MAX : at;
    s->mix_weights[s->mix_count++] = w;
    return 0;
}

/* Composes this call's groups with the fades under way: s->mix_groups / mix_weights. Returns
   0, or -1 when out of memory (the caller then surfaces the groups as given). */
static int surf_blend(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                      const float *weights, double now, double span)
{
    s->mix_count = 0;
    s->mix_ball_count = 0;
    if (s->have_prev && !(now >= s->prev_time)) {
        while (s->fade_count)
            surf_fade_drop(s, s->fade_count - 1); /* time went back: a new run */
        s->have_prev = 0;
    }
    for (uint32_t i = s->fade_count; i-- > 0;)
        if (!(now - s->fade[i].start < span))
            surf_fade_drop(s, i);

    uint32_t n;
    float rmax;
    if (surf_flatten(s, groups, count, &n, &rmax) != 0)
        return -1;
    float tol = 0.25f * rmax;
    if (tol < SURF_MATCH_MIN_TOL)
        tol = SURF_MATCH_MIN_TOL;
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

    /* Follow each merged part into its new group: the nearest free ball there of each of its
       balls of the last call. */
    p = s->taken;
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
            surf_fade_drop(s, i);
            /* the moved fade (if any) keeps its index in taken[]: renumber it */
            for (uint32_t j = 0; j < n && i < s->fade_count; j++)
                if (s->taken[j] == 1 + s->fade_count)
                    s->taken[j] = (uint8_t)(1 + i);
            continue;
        }
        if (f->merge)
            f->part_count = kept;
    }

    /* The mix: every group as given, less the balls of parts still merging, which go on as
       groups of their own; then one bridge group per fade. */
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
    for (uint32_t i = 0; i < s->fade_count; i++) {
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
            continue;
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
            }
        }
    }
    for (uint32_t g = 0; g < s->mix_count; g++)
        if (s->mix_at[g] != SIZE_MAX)
            s->mix_groups[g].balls = s->mix_balls + s->mix_at[g];
    return 0;
}

/* Remembers this call's groups (usable balls, by blob id) for the next call's blending. */
static int surf_blend_remember(lava_surface *s, const lava_metaball_group *groups,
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

/* Moves the group's vertices (those from v0 on, in triangles from index i0 on) half their
   neighbouring chords' mean sag along their normals. Marching cubes' vertices lie on the
   surface and its facets inside it where it is convex (outside where concave), sagging by
   about (n_v - n_u).(v - u) / 8 at an edge's middle; half that outwards makes the mesh
   straddle the surface instead: the volume's bias halves, so does the largest distance to
   the surface, and every vertex stays within about 0.02 cell of it. */
static void surf_settle(lava_surface *s, uint32_t v0, uint32_t i0)
{
    lava_geometry *g = s->out;
    uint32_t nv = g->vertex_count - v0;
    if (nv == 0)
        return;
    void *p = s->sag;
    if (surf_grow(&p, &s->sag_cap, 2 * (size_t)nv, sizeof(float)) != 0) {
        surf_fail_oom(s);
        return;
    }
    s->sag = p;
    memset(s->sag, 0, 2 * (size_t)nv * sizeof(float));
    for (uint32_t i = i0; i + 2 < g->index_count; i += 3)
        for (int k = 0; k < 3; k++) {
            uint32_t a = g->indices[i + k], b = g->indices[i + (k + 1) % 3];
            const lava_vertex *va = &g->vertices[a], *vb = &g->vertices[b];
            float sag = 0.0f;
            for (int c = 0; c < 3; c++)
                sag += (vb->normal[c] - va->normal[c]) * (vb->position[c] - va->position[c]);
            sag *= 0.125f;
            s->sag[2 * (a - v0)] += sag;
            s->sag[2 * (a - v0) + 1] += 1.0f;
            s->sag[2 * (b - v0)] += sag;
            s->sag[2 * (b - v0) + 1] += 1.0f;
        }
    const float lim = 0.05f * s->h;
    for (uint32_t v = 0; v < nv; v++) {
        float d = 0.0f;
        if (s->sag[2 * v + 1] > 0.0f)
            d = 0.5f * s->sag[2 * v] / s->sag[2 * v + 1];
        d = d > lim ? lim : d < -lim ? -lim : d;
        s->sag[2 * v] = d;
        lava_vertex *x = &g->vertices[v0 + v];
        for (int c = 0; c < 3; c++)
            x->position[c] += d * x->normal[c];
    }
    /* A sliver (crossings all but at one corner) may turn over when its vertices move apart:
       the vertices of a triangle facing against its normals go back where they were, for at
       most 8 passes (a facet that faced so before the move, which a pinch between balls can
       make, stays as it was). */
    for (int pass = 0; pass < 8; pass++) {
        int undone = 0;
        for (uint32_t i = i0; i + 2 < g->index_count; i += 3) {
            const uint32_t *t = &g->indices[i];
            const lava_vertex *a = &g->vertices[t[0]], *b = &g->vertices[t[1]],
                              *c = &g->vertices[t[2]];
            float u[3], w[3], n[3], m[3];
            for (int k = 0; k < 3; k++) {
                u[k] = b->position[k] - a->position[k];
                w[k] = c->position[k] - a->position[k];
                m[k] = a->normal[k] + b->normal[k] + c->normal[k];
            }
            n[0] = u[1] * w[2] - u[2] * w[1];
            n[1] = u[2] * w[0] - u[0] * w[2];
            n[2] = u[0] * w[1] - u[1] * w[0];
            if (surf_dot(n, m) > 0.0f)
                continue;
            for (int k = 0; k < 3; k++) {
                float *d = &s->sag[2 * (t[k] - v0)];
                if (*d == 0.0f)
                    continue;
                lava_vertex *x = &g->vertices[t[k]];
                for (int q = 0; q < 3; q++)
                    x->position[q] -= *d * x->normal[q];
                *d = 0.0f;
                undone = 1;
            }
        }
        if (!undone)
            break;
    }
}

static double surf_clamp(double v, double lo, double hi)
{
    return v < lo ? lo : v > hi ? hi : v;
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
    memset(&s->rep, 0, sizeof s->rep);
    lava_surface_report *r = &s->rep;

    /* Bounds, then the cell inside them. */
    double lo = o.min_cell, hi = o.max_cell;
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
    if (lo != o.min_cell || hi != o.max_cell)
        r->flags |= LAVA_SURFACE_BOUNDS_CLAMPED;
    double cell = o.cell_size;
    if (!isfinite(cell) || cell <= 0.0)
        cell = LAVA_SURFACE_DEFAULT_CELL;
    cell = surf_clamp(cell, lo, hi);
    if (cell != o.cell_size)
        r->flags |= LAVA_SURFACE_CELL_CLAMPED;
    double thr = o.threshold;
    if (!isfinite(thr))
        thr = LAVA_SURFACE_DEFAULT_THRESHOLD;
    thr = surf_clamp(thr, 1e-3, 1e3);
    if (thr != o.threshold)
        r->flags |= LAVA_SURFACE_THRESHOLD_CLAMPED;
    double y0 = isnan(o.y_min) ? -INFINITY : o.y_min;
    double y1 = isnan(o.y_max) ? INFINITY : o.y_max;
    if (isnan(o.y_min) || isnan(o.y_max))
        r->flags |= LAVA_SURFACE_OPTIONS_CLAMPED;

    s->h = (float)cell;
    for (int d = 1; d < 8; d++)
        s->inv_edge2[d] = 1.0f / (s->h * s->h * (float)((d & 1) + ((d >> 1) & 1) + (d >> 2)));
    s->max_triangles = o.max_triangles ? o.max_triangles : LAVA_SURFACE_DEFAULT_MAX_TRIANGLES;
    if (s->max_triangles > LAVA_SURFACE_HARD_MAX_TRIANGLES)
        s->max_triangles = LAVA_SURFACE_HARD_MAX_TRIANGLES;
    s->max_cells = o.max_cells ? o.max_cells : LAVA_SURFACE_DEFAULT_MAX_CELLS;
    if (s->max_cells > LAVA_SURFACE_HARD_MAX_CELLS)
        s->max_cells = LAVA_SURFACE_HARD_MAX_CELLS;
    s->brick_limit = (uint32_t)(s->max_cells / SURF_CELLS_PER_BRICK) + SURF_MIN_BRICKS;
    /* Visible cell rows: j*h < y1 and (j+1)*h > y0. */
    double jl = floor(y0 / cell), jh = ceil(y1 / cell) - 1.0;
    s->j_min = (int)surf_clamp(jl, -LATTICE_SAFE, LATTICE_SAFE);
    s->j_max = (int)surf_clamp(jh, -LATTICE_SAFE, LATTICE_SAFE);
    s->out = out;
    s->stop = 0;
    r->cell_size = cell;
    r->threshold = thr;

    /* With blending, the groups surfaced are this call's composed with the fades under way. */
    const lava_metaball_group *all = groups;
    const float *weights = o.group_weights;
    uint32_t total = count;
    int blending = groups && o.blend_time > 0.0 && isfinite(o.blend_time) && isfinite(o.time);
    if (blending) {
        if (surf_blend(s, groups, count, o.group_weights, o.time, o.blend_time) == 0) {
            all = s->mix_groups;
            weights = s->mix_weights;
            total = s->mix_count;
        } else {
            r->flags |= LAVA_SURFACE_OUT_OF_MEMORY; /* drawn unblended */
        }
    } else {
        while (s->fade_count)
            surf_fade_drop(s, s->fade_count - 1);
        s->have_prev = 0;
    }

    for (uint32_t gi = 0; all && gi < total && !s->stop; gi++) {
        const lava_metaball_group *g = &all[gi];
        double w = 1.0;
        if (weights) {
            w = weights[gi];
            if (!(w >= 0.0 && w <= 1.0)) {
                w = isnan(w) ? 1.0 : surf_clamp(w, 0.0, 1.0);
                r->flags |= LAVA_SURFACE_OPTIONS_CLAMPED;
            }
        }
        if (!g->balls || g->ball_count == 0 || w <= 0.0 || s->j_min > s->j_max) {
            r->groups_skipped++;
            continue;
        }
        float centroid[3];
        uint32_t bad;
        int64_t n = surf_load_group(s, g, y0 - cell, y1 + cell, centroid, &bad);
        if (n < 0) {
            surf_fail_oom(s);
            break;
        }
        r->balls_skipped += bad;
        if (n == 0) {
            r->groups_skipped++;
            continue;
        }
        r->balls_used += (uint32_t)n;
        r->groups_surfaced++;
        s->level = (float)(thr / w);
        surf_new_generation(s);
        float extent = 0.0f;
        for (uint32_t i = 0; i < (uint32_t)n; i++) {
            float dx = s->bx[i] - centroid[0], dy = s->by[i] - centroid[1],
                  dz = s->bz[i] - centroid[2];
            float d = sqrtf(dx * dx + dy * dy + dz * dz);
            extent = d > extent ? d : extent;
        }
        uint32_t v0 = out->vertex_count, i0 = out->index_count;
        for (uint32_t i = 0; i < (uint32_t)n && !s->stop; i++)
            surf_seed(s, i, 2.0f * extent);
        surf_settle(s, v0, i0);
    }
    if (blending && surf_blend_remember(s, groups, count, o.time) != 0)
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
