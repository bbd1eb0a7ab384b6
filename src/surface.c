/* Isosurface extractor: per-group marching tetrahedra seeded from the balls and flood-filled over
   surface cells only, with a hashed corner cache, edge-welded vertices and a ball bucket grid. */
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

#define SURF_LANES 4
#define SURF_EDGES 19 /* 12 cube edges, 6 face diagonals, 1 main diagonal (Freudenthal split) */

struct lava_surface {
    surf_table corners; /* corner key -> field sum (float bits) */
    surf_table edges;   /* corner key << 3 | direction -> output vertex index */
    surf_table cells;   /* visited cells (keyed by their lowest corner) */
    uint32_t gen;

    /* Current group's balls, sorted by bucket, structure of arrays. */
    float *bx, *by, *bz, *br2, *binv, *bt;
    /* Balls that reach the cell being processed (cell valid while in_cell). */
    float *cx, *cy, *cz, *cinv, *ct;
    uint32_t cand_count;
    int cand_ready, in_cell;
    int cell[3];
    lava_ball *tmp;
    uint32_t *tmp_bucket;
    uint32_t ball_cap, ball_count;
    uint32_t *bucket_start; /* nb + 1 prefix sums */
    uint32_t bucket_cap;
    int nx, ny, nz;
    float ox, oy, oz, inv_bs, bs, rmax;
    float lo[3], hi[3]; /* bounding box of the group's centres */

    int32_t *stack; /* cells to visit, 3 ints each */
    size_t stack_cap, stack_len;

    /* Per call. */
    float h, level;
    int j_min, j_max; /* visible cell rows */
    int refine_steps;
    uint32_t max_triangles;
    uint64_t max_cells;
    int stop;
    lava_geometry *out;
    lava_surface_report rep;

    /* Cube case tables built once at create: triangles as triples of edge ids, wound so
       the geometric normal points from the inside corners to the outside ones. */
    uint8_t edge_a[SURF_EDGES], edge_dir[SURF_EDGES];
    uint8_t ntri[256];
    uint8_t tri[256][12][3];
};

static void surf_corner_pos(int c, float p[3])
{
    p[0] = (float)(c & 1);
    p[1] = (float)((c >> 1) & 1);
    p[2] = (float)((c >> 2) & 1);
}

static void surf_sub(const float a[3], const float b[3], float r[3])
{
    r[0] = a[0] - b[0];
    r[1] = a[1] - b[1];
    r[2] = a[2] - b[2];
}

static void surf_cross(const float a[3], const float b[3], float r[3])
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

static float surf_dot(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Appends triangle (e0, e1, e2) of tet edges (pairs of cube corners), wound so that its normal
   at edge midpoints has a positive dot with `dir`. The winding found at midpoints holds for
   any vertex positions along the edges: such a triangle never degenerates and never has the
   reference corner in its plane while its vertices stay inside their edges. */
static void surf_add_tri(lava_surface *s, int mask, const int e[3][2], int ref_corner,
                         int away)
{
    float m[3][3], pr[3], u[3], v[3], n[3], d[3];
    for (int k = 0; k < 3; k++) {
        float a[3], b[3];
        surf_corner_pos(e[k][0], a);
        surf_corner_pos(e[k][1], b);
        for (int c = 0; c < 3; c++)
            m[k][c] = 0.5f * (a[c] + b[c]);
    }
    surf_corner_pos(ref_corner, pr);
    surf_sub(m[1], m[0], u);
    surf_sub(m[2], m[0], v);
    surf_cross(u, v, n);
    if (away)
        surf_sub(m[0], pr, d);   /* normal points away from an inside corner */
    else
        surf_sub(pr, m[0], d);   /* normal points towards an outside corner */
    int order[3] = {0, 1, 2};
    if (surf_dot(n, d) < 0.0f) {
        order[1] = 2;
        order[2] = 1;
    }
    uint8_t *t = s->tri[mask][s->ntri[mask]++];
    for (int k = 0; k < 3; k++) {
        int a = e[order[k]][0], b = e[order[k]][1];
        int lo = (a & b) == a ? a : b;
        int hi = lo == a ? b : a;
        int id = -1;
        for (int q = 0; q < SURF_EDGES; q++)
            if (s->edge_a[q] == lo && s->edge_dir[q] == (hi ^ lo))
                id = q;
        t[k] = (uint8_t)id;
    }
}

static void surf_build_tables(lava_surface *s)
{
    int n = 0;
    for (int a = 0; a < 8; a++)
        for (int d = 1; d < 8; d++)
            if ((a & d) == 0) {
                s->edge_a[n] = (uint8_t)a;
                s->edge_dir[n] = (uint8_t)d;
                n++;
            }
    /* Six tets along the main diagonal, one per axis order: monotone paths 0 -> 7, the same
       in every cell, so neighbouring cells split their shared faces identically. */
    static const int perm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    memset(s->ntri, 0, sizeof s->ntri);
    for (int mask = 0; mask < 256; mask++) {
        for (int t = 0; t < 6; t++) {
            int v[4];
            v[0] = 0;
            v[1] = 1 << perm[t][0];
            v[2] = v[1] | (1 << perm[t][1]);
            v[3] = 7;
            int in[4], out[4], ni = 0, no = 0;
            for (int k = 0; k < 4; k++) {
                if (mask & (1 << v[k]))
                    in[ni++] = v[k];
                else
                    out[no++] = v[k];
            }
            if (ni == 1) {
                int e[3][2] = {{in[0], out[0]}, {in[0], out[1]}, {in[0], out[2]}};
                surf_add_tri(s, mask, e, in[0], 1);
            } else if (ni == 3) {
                int e[3][2] = {{out[0], in[0]}, {out[0], in[1]}, {out[0], in[2]}};
                surf_add_tri(s, mask, e, out[0], 0);
            } else if (ni == 2) {
                /* Quad A B C D on edges i1o1, i1o2, i2o2, i2o1, split along A-C. */
                int e1[3][2] = {{in[0], out[0]}, {in[0], out[1]}, {in[1], out[1]}};
                int e2[3][2] = {{in[0], out[0]}, {in[1], out[1]}, {in[1], out[0]}};
                surf_add_tri(s, mask, e1, in[0], 1);
                surf_add_tri(s, mask, e2, in[1], 1);
            }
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
    o.refine_steps = 1;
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
    free(s->corners.slots);
    free(s->edges.slots);
    free(s->cells.slots);
    free(s->bx);
    free(s->by);
    free(s->bz);
    free(s->br2);
    free(s->binv);
    free(s->bt);
    free(s->cx);
    free(s->cy);
    free(s->cz);
    free(s->cinv);
    free(s->ct);
    free(s->tmp);
    free(s->tmp_bucket);
    free(s->bucket_start);
    free(s->stack);
    free(s);
}

/* Empties the three tables for a new group. */
static void surf_new_generation(lava_surface *s)
{
    s->gen++;
    if (s->gen == 0) {
        /* Wrapped after 2^32 groups: stale stamps could collide, so wipe once. */
        surf_table *ts[3] = {&s->corners, &s->edges, &s->cells};
        for (int i = 0; i < 3; i++)
            if (ts[i]->slots)
                memset(ts[i]->slots, 0, ((size_t)ts[i]->mask + 1) * sizeof *ts[i]->slots);
        s->gen = 1;
    }
    s->corners.count = s->edges.count = s->cells.count = 0;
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
    float **fs[11] = {&s->bx, &s->by, &s->bz, &s->br2, &s->binv, &s->bt,
                      &s->cx, &s->cy, &s->cz, &s->cinv, &s->ct};
    for (int i = 0; i < 11; i++) {
        /* SURF_LANES spare entries: vector loops may read past a row's end (masked off). */
        float *q = realloc(*fs[i], ((size_t)cap + SURF_LANES) * sizeof(float));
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
    for (uint32_t j = n; j < n + SURF_LANES; j++)
        s->bx[j] = s->by[j] = s->bz[j] = s->br2[j] = s->binv[j] = s->bt[j] = 0.0f;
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

/* The kernel loops run over a contiguous span of balls SURF_LANES at a time with GCC/Clang
   vector extensions (plain SSE2 on x86-64), masking lanes past the span's end (the arrays
   carry SURF_LANES spare entries); other compilers, or -DLAVA_SURFACE_SCALAR, get the
   scalar loops. */
#if (defined(__GNUC__) || defined(__clang__)) && !defined(LAVA_SURFACE_SCALAR)
#define SURF_SIMD 1
typedef float surf_acc __attribute__((vector_size(16)));
typedef int32_t surf_vi __attribute__((vector_size(16)));

static inline surf_acc surf_load(const float *p)
{
    surf_acc v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline float surf_total(surf_acc v)
{
    return (v[0] + v[1]) + (v[2] + v[3]);
}

static inline surf_acc surf_splat(float f)
{
    surf_acc v = {f, f, f, f};
    return v;
}

static inline surf_acc surf_vmax(surf_acc a, surf_acc b)
{
    surf_vi m = a > b;
    return (surf_acc)(((surf_vi)a & m) | ((surf_vi)b & ~m));
}
#else
typedef float surf_acc;

static inline float surf_total(surf_acc v)
{
    return v;
}

static inline surf_acc surf_splat(float f)
{
    return f;
}
#endif

typedef struct surf_span {
    const float *x, *y, *z, *inv, *t;
} surf_span;

/* Adds sum of (1 - d^2/R^2)^3 over balls [i0, i1) of b at p to *acc. */
static inline void surf_span_sum(const surf_span *b, uint32_t i0, uint32_t i1, float px,
                                 float py, float pz, surf_acc *acc)
{
#ifdef SURF_SIMD
    const surf_acc vpx = surf_splat(px), vpy = surf_splat(py), vpz = surf_splat(pz);
    const surf_acc one = surf_splat(1.0f), zero = surf_splat(0.0f);
    const surf_vi lane = {0, 1, 2, 3};
    surf_acc a0 = *acc;
    for (uint32_t i = i0; i < i1; i += SURF_LANES) {
        surf_acc dx = vpx - surf_load(b->x + i), dy = vpy - surf_load(b->y + i),
                 dz = vpz - surf_load(b->z + i);
        surf_acc a = one - (dx * dx + dy * dy + dz * dz) * surf_load(b->inv + i);
        surf_vi live = (a > zero) & ((lane + (int32_t)i) < (int32_t)i1);
        a = (surf_acc)((surf_vi)a & live);
        a0 += a * a * a;
    }
    *acc = a0;
#else
    float sum = *acc;
    for (uint32_t i = i0; i < i1; i++) {
        float dx = px - b->x[i], dy = py - b->y[i], dz = pz - b->z[i];
        float a = 1.0f - (dx * dx + dy * dy + dz * dz) * b->inv[i];
        if (a > 0.0f)
            sum += a * a * a;
    }
    *acc = sum;
#endif
}

/* Adds the kernel sum, its gradient (acc[1..3]) and the temperature-weighted sum (acc[4])
   over balls [i0, i1). One ball's gradient is -6 (1 - d^2/R^2)^2 / R^2 * (p - c). */
static inline void surf_span_full(const surf_span *b, uint32_t i0, uint32_t i1, const float p[3],
                                  surf_acc acc[5])
{
#ifdef SURF_SIMD
    const surf_acc vpx = surf_splat(p[0]), vpy = surf_splat(p[1]), vpz = surf_splat(p[2]);
    const surf_acc one = surf_splat(1.0f), zero = surf_splat(0.0f), six = surf_splat(-6.0f);
    const surf_vi lane = {0, 1, 2, 3};
    for (uint32_t i = i0; i < i1; i += SURF_LANES) {
        surf_acc dx = vpx - surf_load(b->x + i), dy = vpy - surf_load(b->y + i),
                 dz = vpz - surf_load(b->z + i);
        surf_acc inv = surf_load(b->inv + i);
        surf_acc a = one - (dx * dx + dy * dy + dz * dz) * inv;
        surf_vi live = (a > zero) & ((lane + (int32_t)i) < (int32_t)i1);
        a = (surf_acc)((surf_vi)a & live);
        surf_acc a2 = a * a, k = a2 * a, dk = six * a2 * inv;
        acc[0] += k;
        acc[1] += dk * dx;
        acc[2] += dk * dy;
        acc[3] += dk * dz;
        acc[4] += k * surf_load(b->t + i);
    }
#else
    for (uint32_t i = i0; i < i1; i++) {
        float dx = p[0] - b->x[i], dy = p[1] - b->y[i], dz = p[2] - b->z[i];
        float a = 1.0f - (dx * dx + dy * dy + dz * dz) * b->inv[i];
        if (a <= 0.0f)
            continue;
        float a2 = a * a, k = a2 * a, dk = -6.0f * a2 * b->inv[i];
        acc[0] += k;
        acc[1] += dk * dx;
        acc[2] += dk * dy;
        acc[3] += dk * dz;
        acc[4] += k * b->t[i];
    }
#endif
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

static inline surf_span surf_sorted(const lava_surface *s)
{
    surf_span b = {s->bx, s->by, s->bz, s->binv, s->bt};
    return b;
}

/* Unweighted kernel sum at p straight from the bucket grid (used by the seed walks). */
static float surf_field_sum(const lava_surface *s, float px, float py, float pz)
{
    surf_span b = surf_sorted(s);
    surf_acc acc = surf_splat(0.0f);
    const float p[3] = {px, py, pz};
    SURF_FOR_RUNS(s, p, p, i0, i1, { surf_span_sum(&b, i0, i1, px, py, pz, &acc); });
    return surf_total(acc);
}

/* Copies the balls whose support meets the current cell into the candidate arrays, so the
   cell's new corners and vertices each scan one short contiguous list. */
static void surf_gather(lava_surface *s)
{
    float h = s->h;
    float lo[3] = {(float)(s->cell[0] * (double)h), (float)(s->cell[1] * (double)h),
                   (float)(s->cell[2] * (double)h)};
    float hi[3] = {lo[0] + h, lo[1] + h, lo[2] + h};
    uint32_t n = 0;
#ifdef SURF_SIMD
    const surf_acc zero = surf_splat(0.0f);
    const surf_acc l0 = surf_splat(lo[0]), l1 = surf_splat(lo[1]), l2 = surf_splat(lo[2]);
    const surf_acc h0 = surf_splat(hi[0]), h1 = surf_splat(hi[1]), h2 = surf_splat(hi[2]);
    const surf_vi lane = {0, 1, 2, 3};
    SURF_FOR_RUNS(s, lo, hi, i0, i1, {
        for (uint32_t i = i0; i < i1; i += SURF_LANES) {
            surf_acc x = surf_load(s->bx + i), y = surf_load(s->by + i), z = surf_load(s->bz + i);
            surf_acc gx = surf_vmax(surf_vmax(l0 - x, x - h0), zero);
            surf_acc gy = surf_vmax(surf_vmax(l1 - y, y - h1), zero);
            surf_acc gz = surf_vmax(surf_vmax(l2 - z, z - h2), zero);
            surf_vi hit = (gx * gx + gy * gy + gz * gz < surf_load(s->br2 + i)) &
                          ((lane + (int32_t)i) < (int32_t)i1);
            int bits = (hit[0] & 1) | (hit[1] & 2) | (hit[2] & 4) | (hit[3] & 8);
            while (bits) {
                uint32_t j = i + (uint32_t)__builtin_ctz((unsigned)bits);
                bits &= bits - 1;
                s->cx[n] = s->bx[j];
                s->cy[n] = s->by[j];
                s->cz[n] = s->bz[j];
                s->cinv[n] = s->binv[j];
                s->ct[n] = s->bt[j];
                n++;
            }
        }
    });
#else
    SURF_FOR_RUNS(s, lo, hi, i0, i1, {
        for (uint32_t i = i0; i < i1; i++) {
            float gx = surf_gap(lo[0], hi[0], s->bx[i], 0.0f);
            float gy = surf_gap(lo[1], hi[1], s->by[i], 0.0f);
            float gz = surf_gap(lo[2], hi[2], s->bz[i], 0.0f);
            /* Branch-free compaction: always copy, keep it only if the support meets the
               cell (about half do, which a branch would mispredict). */
            s->cx[n] = s->bx[i];
            s->cy[n] = s->by[i];
            s->cz[n] = s->bz[i];
            s->cinv[n] = s->binv[i];
            s->ct[n] = s->bt[i];
            n += gx * gx + gy * gy + gz * gz < s->br2[i];
        }
    });
#endif
    for (uint32_t j = n; j < n + SURF_LANES; j++)
        s->cx[j] = s->cy[j] = s->cz[j] = s->cinv[j] = s->ct[j] = 0.0f;
    s->cand_count = n;
    s->cand_ready = 1;
}

static inline surf_span surf_candidates(lava_surface *s)
{
    if (!s->cand_ready)
        surf_gather(s);
    surf_span b = {s->cx, s->cy, s->cz, s->cinv, s->ct};
    return b;
}

/* Kernel sum at p, which lies in the current cell. */
static float surf_cell_sum(lava_surface *s, float px, float py, float pz)
{
    surf_span b = surf_candidates(s);
    surf_acc acc = surf_splat(0.0f);
    surf_span_sum(&b, 0, s->cand_count, px, py, pz, &acc);
    return surf_total(acc);
}

/* Kernel sum at p (in the current cell) and its derivative along d. */
static float surf_cell_sum_dir(lava_surface *s, const float p[3], const float d[3], float *df)
{
    surf_span b = surf_candidates(s);
    surf_acc f = surf_splat(0.0f), fd = surf_splat(0.0f);
#ifdef SURF_SIMD
    const surf_acc vpx = surf_splat(p[0]), vpy = surf_splat(p[1]), vpz = surf_splat(p[2]);
    const surf_acc vdx = surf_splat(d[0]), vdy = surf_splat(d[1]), vdz = surf_splat(d[2]);
    const surf_acc one = surf_splat(1.0f), zero = surf_splat(0.0f), six = surf_splat(-6.0f);
    const surf_vi lane = {0, 1, 2, 3};
    for (uint32_t i = 0; i < s->cand_count; i += SURF_LANES) {
        surf_acc dx = vpx - surf_load(b.x + i), dy = vpy - surf_load(b.y + i),
                 dz = vpz - surf_load(b.z + i);
        surf_acc inv = surf_load(b.inv + i);
        surf_acc a = one - (dx * dx + dy * dy + dz * dz) * inv;
        surf_vi live = (a > zero) & ((lane + (int32_t)i) < (int32_t)s->cand_count);
        a = (surf_acc)((surf_vi)a & live);
        surf_acc a2 = a * a;
        f += a2 * a;
        fd += six * a2 * inv * (dx * vdx + dy * vdy + dz * vdz);
    }
#else
    for (uint32_t i = 0; i < s->cand_count; i++) {
        float dx = p[0] - b.x[i], dy = p[1] - b.y[i], dz = p[2] - b.z[i];
        float a = 1.0f - (dx * dx + dy * dy + dz * dz) * b.inv[i];
        if (a <= 0.0f)
            continue;
        f += a * a * a;
        fd += -6.0f * a * a * b.inv[i] * (dx * d[0] + dy * d[1] + dz * d[2]);
    }
#endif
    *df = surf_total(fd);
    return surf_total(f);
}

/* Kernel sum, gradient and temperature sum at p, which lies in the current cell. */
static float surf_field_full(lava_surface *s, const float p[3], float g[3], float *tsum)
{
    surf_span b = surf_candidates(s);
    surf_acc acc[5];
    for (int c = 0; c < 5; c++)
        acc[c] = surf_splat(0.0f);
    surf_span_full(&b, 0, s->cand_count, p, acc);
    g[0] = surf_total(acc[1]);
    g[1] = surf_total(acc[2]);
    g[2] = surf_total(acc[3]);
    *tsum = surf_total(acc[4]);
    return surf_total(acc[0]);
}

static inline uint64_t surf_key(int i, int j, int k)
{
    return (uint64_t)(uint32_t)(i + LATTICE_HALF) | ((uint64_t)(uint32_t)(j + LATTICE_HALF) << 20) |
           ((uint64_t)(uint32_t)(k + LATTICE_HALF) << 40);
}

static void surf_fail_oom(lava_surface *s)
{
    s->rep.flags |= LAVA_SURFACE_OUT_OF_MEMORY;
    s->stop = 1;
}

/* Field sum at one lattice corner, evaluated once per group; 0 when out of memory (then
   s->stop is set). */
static float surf_corner(lava_surface *s, int i, int j, int k)
{
    if (surf_table_reserve(&s->corners, s->gen) != 0) {
        surf_fail_oom(s);
        return 0.0f;
    }
    uint64_t key = surf_key(i, j, k);
    int found;
    surf_slot *sl = surf_table_find(&s->corners, s->gen, key, &found);
    float f;
    if (found) {
        memcpy(&f, &sl->val, sizeof f);
        return f;
    }
    float px = (float)(i * (double)s->h), py = (float)(j * (double)s->h),
          pz = (float)(k * (double)s->h);
    if (s->in_cell) {
        f = surf_cell_sum(s, px, py, pz);
    } else {
        f = surf_field_sum(s, px, py, pz);
    }
    uint32_t bits;
    memcpy(&bits, &f, sizeof bits);
    surf_table_claim(&s->corners, sl, s->gen, key, bits);
    s->rep.field_samples++;
    return f;
}

/* Field sums at a cell's eight corners (each lattice corner evaluated once per group);
   returns the inside mask (bit c set when corner c is inside), or -1 when out of memory. */
static int surf_cell_corners(lava_surface *s, int ci, int cj, int ck, float v[8])
{
    int mask = 0;
    for (int c = 0; c < 8; c++) {
        v[c] = surf_corner(s, ci + (c & 1), cj + ((c >> 1) & 1), ck + (c >> 2));
        if (v[c] > s->level)
            mask |= 1 << c;
    }
    return s->stop ? -1 : mask;
}

/* Root between t and te of the quadratic q with q(t) = y, q'(t) = dy, q(te) = ye, where y and
   ye have opposite signs (so there is one); regula falsi if rounding loses it. Always returns
   a finite value between t and te. */
static float surf_root(float t, float y, float dy, float te, float ye)
{
    float w = te - t;
    float c = (ye - y - dy * w) / (w * w);
    float lo = w < 0.0f ? w : 0.0f, hi = w < 0.0f ? 0.0f : w;
    float u = -1e30f;
    float disc = dy * dy - 4.0f * c * y;
    if (disc >= 0.0f) {
        /* The stable pair of roots: q = -(b + sign(b) sqrt(D)) / 2, roots q / c and y / q. */
        float r = sqrtf(disc);
        float qq = -0.5f * (dy + (dy < 0.0f ? -r : r));
        float u1 = qq / c, u2 = y / qq;
        if (u1 >= lo && u1 <= hi)
            u = u1;
        else if (u2 >= lo && u2 <= hi)
            u = u2;
    }
    if (!(u >= lo && u <= hi))
        u = y / (y - ye) * w;
    if (!(u >= lo && u <= hi))
        u = 0.5f * w; /* a collapsed bracket (0 / 0): its middle */
    return t + u;
}

/* The welded vertex on edge e of cell (ci, cj, ck), created on first use: placed on the
   surface along the edge, with the normal from the field's gradient there. */
static uint32_t surf_edge_vertex(lava_surface *s, int ci, int cj, int ck, int e, const float v[8])
{
    int a = s->edge_a[e], d = s->edge_dir[e], b = a | d;
    int i = ci + (a & 1), j = cj + ((a >> 1) & 1), k = ck + (a >> 2);
    uint64_t key = surf_key(i, j, k) << 3 | (uint64_t)d;
    if (surf_table_reserve(&s->edges, s->gen) != 0) {
        surf_fail_oom(s);
        return UINT32_MAX;
    }
    int found;
    surf_slot *sl = surf_table_find(&s->edges, s->gen, key, &found);
    if (found)
        return sl->val;

    float h = s->h;
    float p[3] = {(float)(i * (double)h), (float)(j * (double)h), (float)(k * (double)h)};
    float dv[3] = {(d & 1) ? h : 0.0f, (d & 2) ? h : 0.0f, (d & 4) ? h : 0.0f};
    float fp = v[a], fq = v[b];
    /* Bracket [ta, tb] with the field's sign change, narrowed by samples of the field and its
       derivative along the edge. Each step fits the quadratic through the sample (value and
       slope) and the bracket end of opposite sign, and takes its root between them, which
       always exists: so a vertex never leaves its stretch of the edge (no folds) and does
       not overshoot where the field is flat (measured: plain Newton and regula falsi left
       vertices up to 0.4 cells off the surface; this ~0.01). */
    float ta = 0.0f, ya = fp - s->level, tb = 1.0f, yb = fq - s->level;
    float t = ya / (ya - yb);
    if (!(t >= 0.0f))
        t = 0.0f;
    if (t > 1.0f)
        t = 1.0f;
    float x[3], g[3], tsum, f;
    for (int step = 0; step < s->refine_steps; step++) {
        for (int c = 0; c < 3; c++)
            x[c] = p[c] + t * dv[c];
        float dy;
        float y = surf_cell_sum_dir(s, x, dv, &dy) - s->level;
        s->rep.field_samples++;
        if (y == 0.0f)
            break;
        float te, ye;
        if ((y > 0.0f) == (ya > 0.0f)) {
            ta = t;
            ya = y;
            te = tb;
            ye = yb;
        } else {
            tb = t;
            yb = y;
            te = ta;
            ye = ya;
        }
        t = surf_root(t, y, dy, te, ye);
    }
    /* The normal and temperature come from one full sample at the final position. */
    for (int c = 0; c < 3; c++)
        x[c] = p[c] + t * dv[c];
    f = surf_field_full(s, x, g, &tsum);
    s->rep.field_samples++;
    float n[3] = {-g[0], -g[1], -g[2]};
    float len = sqrtf(surf_dot(n, n));
    if (!(len > 1e-20f) || !isfinite(len)) {
        /* Flat field (a saddle exactly on the lattice): fall back to the edge, inside to out. */
        float sgn = fp > s->level ? 1.0f : -1.0f;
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
    surf_table_claim(&s->edges, sl, s->gen, key, idx);
    s->rep.vertices++;
    return idx;
}

/* Emits the triangles of one cell. */
static void surf_polygonise(lava_surface *s, int ci, int cj, int ck, int mask, const float v[8])
{
    int nt = s->ntri[mask];
    if (nt == 0)
        return;
    if (s->rep.triangles + (uint32_t)nt > s->max_triangles) {
        s->rep.flags |= LAVA_SURFACE_CAP_TRIANGLES;
        s->stop = 1;
        return;
    }
    if (lava_geometry_reserve(s->out, SURF_EDGES, 3u * (uint32_t)nt) != 0) {
        surf_fail_oom(s);
        return;
    }
    uint32_t vid[SURF_EDGES];
    for (int e = 0; e < SURF_EDGES; e++)
        vid[e] = UINT32_MAX;
    /* All vertices first, so a failure leaves no half-built cell behind. */
    for (int t = 0; t < nt; t++)
        for (int c = 0; c < 3; c++) {
            int e = s->tri[mask][t][c];
            if (vid[e] == UINT32_MAX) {
                vid[e] = surf_edge_vertex(s, ci, cj, ck, e, v);
                if (s->stop)
                    return;
            }
        }
    for (int t = 0; t < nt; t++) {
        const uint8_t *e = s->tri[mask][t];
        lava_geometry_push_triangle(s->out, vid[e[0]], vid[e[1]], vid[e[2]]);
    }
    s->rep.triangles += (uint32_t)nt;
}

static int surf_visited(const lava_surface *s, int i, int j, int k)
{
    if (!s->cells.slots)
        return 0;
    int found;
    surf_table_find(&s->cells, s->gen, surf_key(i, j, k), &found);
    return found;
}

/* Marks a cell visited and queues it, unless it is already visited, hidden or over the cap. */
static void surf_push(lava_surface *s, int i, int j, int k)
{
    if (j < s->j_min || j > s->j_max)
        return;
    if (surf_table_reserve(&s->cells, s->gen) != 0) {
        surf_fail_oom(s);
        return;
    }
    int found;
    uint64_t key = surf_key(i, j, k);
    surf_slot *sl = surf_table_find(&s->cells, s->gen, key, &found);
    if (found)
        return;
    if (s->rep.cells_visited >= s->max_cells) {
        s->rep.flags |= LAVA_SURFACE_CAP_CELLS;
        s->stop = 1;
        return;
    }
    void *st = s->stack;
    if (surf_grow(&st, &s->stack_cap, (s->stack_len + 1) * 3, sizeof(int32_t)) != 0) {
        surf_fail_oom(s);
        return;
    }
    s->stack = st;
    surf_table_claim(&s->cells, sl, s->gen, key, 0);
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
        float v[8];
        s->cell[0] = ci;
        s->cell[1] = cj;
        s->cell[2] = ck;
        s->cand_ready = 0; /* gathered on the first sample the cell needs (about half do) */
        s->in_cell = 1;
        int mask = surf_cell_corners(s, ci, cj, ck, v);
        if (mask >= 0)
            surf_polygonise(s, ci, cj, ck, mask, v);
        s->in_cell = 0;
        if (mask < 0)
            return;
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
                if (!surf_visited(s, cell[0], cell[1], cell[2]))
                    surf_flood(s, cell[0], cell[1], cell[2]);
                return; /* one visible cell is enough: the flood reaches the others */
            }
            return;
        }
        p[axis] = q[axis];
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
    if (o.refine_steps < 0 || o.refine_steps > 4) {
        o.refine_steps = o.refine_steps < 0 ? 0 : 4;
        r->flags |= LAVA_SURFACE_OPTIONS_CLAMPED;
    }
    double y0 = isnan(o.y_min) ? -INFINITY : o.y_min;
    double y1 = isnan(o.y_max) ? INFINITY : o.y_max;
    if (isnan(o.y_min) || isnan(o.y_max))
        r->flags |= LAVA_SURFACE_OPTIONS_CLAMPED;

    s->h = (float)cell;
    s->refine_steps = o.refine_steps;
    s->max_triangles = o.max_triangles ? o.max_triangles : LAVA_SURFACE_DEFAULT_MAX_TRIANGLES;
    if (s->max_triangles > LAVA_SURFACE_HARD_MAX_TRIANGLES)
        s->max_triangles = LAVA_SURFACE_HARD_MAX_TRIANGLES;
    s->max_cells = o.max_cells ? o.max_cells : LAVA_SURFACE_DEFAULT_MAX_CELLS;
    if (s->max_cells > LAVA_SURFACE_HARD_MAX_CELLS)
        s->max_cells = LAVA_SURFACE_HARD_MAX_CELLS;
    /* Visible cell rows: j*h < y1 and (j+1)*h > y0. */
    double jl = floor(y0 / cell), jh = ceil(y1 / cell) - 1.0;
    s->j_min = (int)surf_clamp(jl, -LATTICE_SAFE, LATTICE_SAFE);
    s->j_max = (int)surf_clamp(jh, -LATTICE_SAFE, LATTICE_SAFE);
    s->out = out;
    s->stop = 0;
    r->cell_size = cell;
    r->threshold = thr;

    for (uint32_t gi = 0; groups && gi < count && !s->stop; gi++) {
        const lava_metaball_group *g = &groups[gi];
        double w = 1.0;
        if (o.group_weights) {
            w = o.group_weights[gi];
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
        for (uint32_t i = 0; i < (uint32_t)n && !s->stop; i++)
            surf_seed(s, i, 2.0f * extent);
    }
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
