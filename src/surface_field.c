/* The surface extractor's field: a group's balls sorted into a bucket grid, and dense 8^3
   bricks of lattice corners (field, gradient, temperature) filled by splatting the balls near. */
#include "surface_internal.h"

/* Empties the brick table and the bricks for a new group. */
void lava_surface_new_generation(lava_surface *s)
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

int lava_surface_reserve_balls(lava_surface *s, uint32_t n)
{
    if (n <= s->ball_cap)
        return 0;
    uint32_t cap = s->ball_cap ? s->ball_cap : 64;
    while (cap < n)
        cap = cap > UINT32_MAX / 2 ? n : cap * 2;
    float **fs[8] = {&s->bx, &s->by, &s->bz, &s->br2, &s->binv, &s->bt, &s->bw, &s->tmp_w};
    int8_t **ds[2] = {&s->bseed, &s->tmp_seed};
    for (int i = 0; i < 2; i++) {
        int8_t *q = realloc(*ds[i], (size_t)cap);
        if (!q)
            return -1;
        *ds[i] = q;
    }
    for (int i = 0; i < 8; i++) {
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

/* Sorts balls src[0, n) (centres within lo..hi, largest radius rmax; weights w, NULL = 1;
   seed directions seed, NULL = every ball seeds the nearest way) into a uniform bucket grid
   (bucket = rmax, dimensions capped linear in n) by counting sort, into the structure of
   arrays the splat and the seeds read. -1 when out of memory. */
static int surf_bucket(lava_surface *s, const lava_ball *src, const float *w,
                       const int8_t *seed, uint32_t n, const float lo[3], const float hi[3],
                       float rmax)
{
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
    memcpy(s->lo, lo, 3 * sizeof *lo);
    memcpy(s->hi, hi, 3 * sizeof *hi);
    s->ball_count = n;

    uint32_t *start = s->bucket_start;
    memset(start, 0, (nb + 1) * sizeof *start);
    for (uint32_t i = 0; i < n; i++) {
        const lava_ball *b = &src[i];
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
        const lava_ball *b = &src[i];
        uint32_t j = start[s->tmp_bucket[i]]++;
        s->bx[j] = b->x;
        s->by[j] = b->y;
        s->bz[j] = b->z;
        s->br2[j] = b->radius * b->radius;
        s->binv[j] = 1.0f / s->br2[j];
        s->bt[j] = b->temperature;
        s->bw[j] = w ? w[i] : 1.0f;
        s->bseed[j] = seed ? seed[i] : SURF_SEED_NEAREST;
    }
    for (size_t b = nb; b > 0; b--)
        start[b] = start[b - 1];
    start[0] = 0;
    return 0;
}

int lava_surface_load_nodes(lava_surface *s, const lava_ball *nodes, const float *w,
                            const int8_t *seed, uint32_t n, const float lo[3],
                            const float hi[3], float rmax)
{
    return surf_bucket(s, nodes, w, seed, n, lo, hi, rmax);
}

/* Gathers the loaded balls onto the nodes of a lattice `cell` wide, each ball shared among
   its eight nearest nodes by trilinear weights (cloud in cell); a node becomes one ball of
   the summed weight at the weighted mean of its balls' centres and temperatures, with
   support `radius`, and seeds a walk if it lies at the wax's edge. The weights move
   continuously with the balls, so the field does too (no ball ever hops from one cluster
   to another), and the centres are the balls' own, so the lattice leaves no imprint. The
   splat's cost goes with the nodes per support cubed, not with the support: at two nodes a
   support a resting blob is as smooth as at three (0.67% of its radius from its ellipsoid,
   tests/test_wax_shape.c) and the surface costs 0.6 of it (2.4 against 3.9 ms a frame of
   the default lamp at 60 s). Writes s->tmp, s->tmp_w and s->tmp_seed and their box;
   returns the node count, or -1 when the lattice would be too large for the group (then
   nothing is merged) or out of memory. */
static int64_t surf_cluster(lava_surface *s, float cell, float radius, float lo[3], float hi[3])
{
    const uint32_t n = s->ball_count;
    float o[3];
    int dim[3];
    double total = 1.0;
    for (int k = 0; k < 3; k++) {
        o[k] = floorf(s->lo[k] / cell) * cell - cell;
        dim[k] = (int)((s->hi[k] - o[k]) / cell) + 3;
        total *= dim[k];
    }
    if (total > 8.0 * n + 4096.0)
        return -1; /* a sparse group: a dense lattice would outgrow its balls */
    size_t nodes = (size_t)total;
    void *p = s->node_acc;
    if (surf_grow(&p, &s->node_cap, nodes * 5, sizeof(double)) != 0)
        return -1;
    s->node_acc = p;
    double *acc = s->node_acc;
    memset(acc, 0, nodes * 5 * sizeof *acc);
    const float inv = 1.0f / cell;
    for (uint32_t i = 0; i < n; i++) {
        const float p3[3] = {s->bx[i], s->by[i], s->bz[i]};
        int c[3];
        float f[3];
        for (int k = 0; k < 3; k++) {
            float u = (p3[k] - o[k]) * inv;
            c[k] = (int)u; /* u > 0: truncation is floor */
            f[k] = u - (float)c[k];
        }
        for (int corner = 0; corner < 8; corner++) {
            int dx = corner & 1, dy = (corner >> 1) & 1, dz = corner >> 2;
            double w = (dx ? f[0] : 1.0f - f[0]) * (dy ? f[1] : 1.0f - f[1]) *
                       (dz ? f[2] : 1.0f - f[2]) * (double)s->bw[i];
            double *a = &acc[(((size_t)(c[0] + dx) * dim[1] + (size_t)(c[1] + dy)) * dim[2] +
                              (size_t)(c[2] + dz)) * 5];
            a[0] += w;
            a[1] += w * p3[0];
            a[2] += w * p3[1];
            a[3] += w * p3[2];
            a[4] += w * s->bt[i];
        }
    }
    for (int k = 0; k < 3; k++) {
        lo[k] = INFINITY;
        hi[k] = -INFINITY;
    }
    uint32_t nc = 0;
    const size_t step[3] = {(size_t)dim[1] * dim[2], (size_t)dim[2], 1};
    for (size_t q = 0; q < nodes; q++) {
        const double *a = &acc[q * 5];
        if (!(a[0] > SURF_NODE_MIN_WEIGHT))
            continue; /* a ball barely reaching this node: its weight lives on the others */
        /* Only a node beside an empty one is at the wax's edge: it seeds a walk that way,
           out to the surface; walks from inside would fill the bricks of the wax's interior,
           which the surface never passes through. The lattice's outer layer is always
           empty (balls reach one node beyond their own cell at most). */
        int8_t seed = SURF_SEED_NONE;
        size_t ix = q / step[0], iy = q / step[1] % (size_t)dim[1], iz = q % (size_t)dim[2];
        const size_t at[3] = {ix, iy, iz};
        for (int axis = 0; axis < 3 && seed == SURF_SEED_NONE; axis++)
            for (int dir = -1; dir <= 1; dir += 2) {
                size_t c = at[axis];
                int edge = dir < 0 ? c == 0 : c + 1 >= (size_t)dim[axis];
                if (edge || !(acc[(dir < 0 ? q - step[axis] : q + step[axis]) * 5] >
                              SURF_NODE_MIN_WEIGHT)) {
                    seed = (int8_t)(1 + axis * 2 + (dir > 0));
                    break;
                }
            }
        s->tmp_seed[nc] = seed;
        if (nc == s->ball_cap)
            break; /* cannot happen: a node holds at least 1e-4 of a ball, 8 nodes a ball */
        lava_ball *t = &s->tmp[nc];
        t->x = (float)(a[1] / a[0]);
        t->y = (float)(a[2] / a[0]);
        t->z = (float)(a[3] / a[0]);
        t->radius = radius;
        t->temperature = (float)(a[4] / a[0]);
        s->tmp_w[nc++] = (float)a[0];
        const float c[3] = {t->x, t->y, t->z};
        for (int k = 0; k < 3; k++) {
            lo[k] = c[k] < lo[k] ? c[k] : lo[k];
            hi[k] = c[k] > hi[k] ? c[k] : hi[k];
        }
    }
    return nc;
}

/* Filters the group's balls and sorts the usable ones into the bucket grid; with a
   support_scale above 1 they are gathered onto lattice nodes and drawn with supports that
   much wider. Returns the number of balls (or nodes) loaded, or -1 when out of memory. */
int64_t lava_surface_load_group(lava_surface *s, const lava_metaball_group *g, double y_lo,
                                double y_hi, float *centroid, uint32_t *bad)
{
    *bad = 0;
    if (lava_surface_reserve_balls(s, g->ball_count) != 0)
        return -1;
    uint32_t n = 0;
    float lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double sum[3] = {0, 0, 0};
    float rmax = 0.0f;
    const float scale = s->support_scale;
    for (uint32_t i = 0; i < g->ball_count; i++) {
        const lava_ball *b = &g->balls[i];
        if (!surf_ball_ok(b)) {
            (*bad)++;
            continue;
        }
        double reach = (double)b->radius * scale;
        if ((double)b->y + reach < y_lo || (double)b->y - reach > y_hi)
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
    s->group_balls = n;
    if (n == 0)
        return 0;
    for (int k = 0; k < 3; k++)
        centroid[k] = (float)(sum[k] / n);
    if (surf_bucket(s, s->tmp, NULL, NULL, n, lo, hi, rmax) != 0)
        return -1;
    if (scale > 1.0f) {
        /* Wider supports: merged onto a lattice when that is smaller, else widened as they
           are. */
        float wide = rmax * scale;
        int64_t nc = surf_cluster(s, wide / SURF_CLUSTERS_PER_SUPPORT, wide, lo, hi);
        if (nc > 0 && nc < n)
            return surf_bucket(s, s->tmp, s->tmp_w, s->tmp_seed, (uint32_t)nc, lo, hi, wide) != 0
                       ? -1
                       : nc;
        for (uint32_t i = 0; i < n; i++) {
            lava_ball *t = &s->tmp[i];
            *t = (lava_ball){s->bx[i], s->by[i], s->bz[i], wide, s->bt[i]};
            s->tmp_w[i] = s->bw[i];
            const float c[3] = {t->x, t->y, t->z};
            for (int k = 0; k < 3; k++) {
                lo[k] = i == 0 || c[k] < lo[k] ? c[k] : lo[k];
                hi[k] = i == 0 || c[k] > hi[k] ? c[k] : hi[k];
            }
        }
        if (surf_bucket(s, s->tmp, s->tmp_w, NULL, n, lo, hi, wide) != 0)
            return -1;
    }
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
                                float dy, float dz, float dyz2, float inv, float tb, float wt)
{
    const surf_v4 zero = {0.0f, 0.0f, 0.0f, 0.0f};
    surf_v4 dx = surf_ld(xs) - cx;
    surf_v4 a = 1.0f - (dx * dx + dyz2) * inv;
    a = (surf_v4)((surf_i4)a & (a > zero));
    surf_v4 a2 = a * a, k = (a2 * a) * wt, w = (-6.0f * inv * wt) * a2;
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
                                float dy, float dz, float dyz2, float inv, float tb, float wt)
{
    float dx = xs[0] - cx, a = 1.0f - (dx * dx + dyz2) * inv;
    if (!(a > 0.0f))
        return;
    float a2 = a * a, k = a2 * a * wt, w = -6.0f * inv * wt * a2;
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
    const float inv = s->binv[m], tb = s->bt[m], wt = s->bw[m];
    float gx = surf_gap(lo[0], hi[0], cx, 0.0f), gy = surf_gap(lo[1], hi[1], cy, 0.0f),
          gz = surf_gap(lo[2], hi[2], cz, 0.0f);
    if (!(gx * gx + gy * gy + gz * gz < r2))
        return; /* the support misses the brick */
    const float r = sqrtf(r2);
    int ia = surf_span_lo(cx, r, inv_h, b->i0) - b->i0,
        ib = surf_span_hi(cx, r, inv_h, b->i0 + n) - b->i0;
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
                surf_row_add(b, row + (uint32_t)q, xs + q, cx, dy, dz, dyz2, inv, tb, wt);
        }
    }
}

static void surf_brick_contact(surf_brick *b, float level, float before);

/* Adds another blob's node m (weight over its blob's level in bw) to the O channels of
   brick b: value and gradient, no temperature. */
static void surf_splat_other(const lava_surface *s, surf_brick *b, uint32_t m,
                             const float lo[3], const float hi[3], const float *xs)
{
    const float h = s->h, inv_h = 1.0f / h;
    const int n = SURF_BRICK - 1;
    const float cx = s->bx[m], cy = s->by[m], cz = s->bz[m], r2 = s->br2[m];
    const float inv = s->binv[m], wt = s->bw[m];
    float gx = surf_gap(lo[0], hi[0], cx, 0.0f), gy = surf_gap(lo[1], hi[1], cy, 0.0f),
          gz = surf_gap(lo[2], hi[2], cz, 0.0f);
    if (!(gx * gx + gy * gy + gz * gz < r2))
        return;
    const float r = sqrtf(r2);
    int ia = surf_span_lo(cx, r, inv_h, b->i0) - b->i0,
        ib = surf_span_hi(cx, r, inv_h, b->i0 + n) - b->i0;
    int ja = surf_span_lo(cy, r, inv_h, b->j0), jb = surf_span_hi(cy, r, inv_h, b->j0 + n);
    int ka = surf_span_lo(cz, r, inv_h, b->k0), kb = surf_span_hi(cz, r, inv_h, b->k0 + n);
    for (int k = ka; k <= kb; k++) {
        float dz = (float)(k * (double)h) - cz;
        for (int j = ja; j <= jb; j++) {
            float dy = (float)(j * (double)h) - cy, dyz2 = dy * dy + dz * dz;
            if (!(dyz2 < r2))
                continue;
            uint32_t row = (uint32_t)((k - b->k0) << (2 * SURF_BRICK_BITS) |
                                      (j - b->j0) << SURF_BRICK_BITS);
            for (int q = ia; q <= ib; q++) {
                float dx = xs[q] - cx, a = 1.0f - (dx * dx + dyz2) * inv;
                if (!(a > 0.0f))
                    continue;
                uint32_t at = row + (uint32_t)q;
                float a2 = a * a, w = -6.0f * inv * wt * a2;
                b->v[at >> 2][SURF_O][at & 3] += a2 * a * wt;
                b->v[at >> 2][SURF_OX][at & 3] += w * dx;
                b->v[at >> 2][SURF_OY][at & 3] += w * dy;
                b->v[at >> 2][SURF_OZ][at & 3] += w * dz;
            }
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
    b->level = s->level;
    b->contact = 0;
    int near_others = s->other_count > 0;
    for (int k = 0; k < 3 && near_others; k++)
        near_others = surf_gap(lo[k], hi[k], s->other_lo[k], s->other_hi[k] - s->other_lo[k]) <
                      s->other_rmax;
    if (near_others) {
        uint32_t end = s->ball_count + s->other_count;
        for (uint32_t m = s->ball_count; m < end; m++)
            surf_splat_other(s, b, m, lo, hi, xs);
        surf_brick_contact(b, s->level, 0.0f);
    }
    s->rep.field_samples += SURF_BRICK_CORNERS;
}

/* Takes level * max(0, O - 1) off each corner's own field and gradient (now: the level the
   brick was last taken at; 0 when it was never), and takes the brick to `level`. */
static void surf_brick_contact(surf_brick *b, float level, float before)
{
    float d = level - before;
    int any = 0;
    for (uint32_t q = 0; q < SURF_BRICK_CORNERS / 4; q++)
        for (int lane = 0; lane < 4; lane++) {
            float o = b->v[q][SURF_O][lane];
            if (!(o > 1.0f))
                continue;
            any = 1;
            float e = o - 1.0f;
            b->v[q][SURF_F][lane] -= d * e;
            for (int c = 0; c < 3; c++)
                b->v[q][SURF_GX + c][lane] -= d * b->v[q][SURF_OX + c][lane];
        }
    b->contact = any;
    b->level = level;
}

void lava_surface_contact_relevel(lava_surface *s)
{
    for (uint32_t u = 0; u < s->brick_used; u++) {
        surf_brick *b = s->brick[u];
        if (b->contact && b->level != s->level)
            surf_brick_contact(b, s->level, b->level);
        else
            b->level = s->level;
    }
}

/* The brick holding lattice corner (i, j, k), filled on first use; NULL when out of memory or
   over the brick cap (then s->stop is set). */
surf_brick *lava_surface_brick_at(lava_surface *s, int i, int j, int k)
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

float lava_surface_field_at(const lava_surface *s, const float p[3])
{
    float sum = 0.0f;
    SURF_FOR_RUNS(s, p, p, r0, r1, {
        for (uint32_t m = r0; m < r1; m++) {
            float dx = p[0] - s->bx[m], dy = p[1] - s->by[m], dz = p[2] - s->bz[m];
            float a = 1.0f - (dx * dx + dy * dy + dz * dz) * s->binv[m];
            if (a > 0.0f)
                sum += a * a * a * s->bw[m];
        }
    });
    return sum;
}
