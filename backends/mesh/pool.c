/* Mesh backend: the pool, a heightfield disc of columns over the glass's bottom that bulges with
   heat and ripples under landing blobs, closed along the glass for drawing and an exact volume. */
#include "sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static uint32_t pool_ring_size(int i) { return i == 0 ? 1u : 6u * (uint32_t)i; }

/* Appends a triangle, turned so that its normal points along `want` (a direction hint). */
static void pool_tri(uint32_t *idx, uint32_t *count, const double *pos, uint32_t a, uint32_t b,
                     uint32_t c, const double want[3])
{
    const double *A = pos + 3 * a, *B = pos + 3 * b, *C = pos + 3 * c;
    double u[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]};
    double v[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
    double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    int flip = n[0] * want[0] + n[1] * want[1] + n[2] * want[2] < 0.0;
    idx[(*count)++] = a;
    idx[(*count)++] = flip ? c : b;
    idx[(*count)++] = flip ? b : c;
}

/* Each column's ring, radial fraction and angle. */
static void pool_columns(lava_mh_pool *p)
{
    int rings = p->rings;
    for (int i = 0; i <= rings; i++) {
        p->ring_start[i + 1] = p->ring_start[i] + pool_ring_size(i);
        for (uint32_t k = 0; k < pool_ring_size(i); k++) {
            uint32_t id = p->ring_start[i] + k;
            p->u[id] = (double)i / rings;
            p->theta[id] = 2.0 * LAVA_MH_PI * k / pool_ring_size(i);
            p->cs[id] = cos(p->theta[id]);
            p->sn[id] = sin(p->theta[id]);
        }
    }
}

/* The top's topology on a flat unit disc: rings zipped together by angle. Returns the index
   count written. */
static uint32_t pool_top(lava_mh_pool *p)
{
    int rings = p->rings;
    double *pos = p->pos;
    for (uint32_t k = 0; k < p->top_count; k++) {
        pos[3 * k] = p->u[k] * cos(p->theta[k]);
        pos[3 * k + 1] = 0.0;
        pos[3 * k + 2] = p->u[k] * sin(p->theta[k]);
    }
    const double up[3] = {0, 1, 0};
    uint32_t count = 0;
    for (int i = 0; i < rings; i++) {
        uint32_t ni = pool_ring_size(i), no = pool_ring_size(i + 1);
        uint32_t si = p->ring_start[i], so = p->ring_start[i + 1], a = 0, b = 0;
        while (a < (i == 0 ? 0u : ni) || b < no) {
            double next_a = (double)(a + 1) / ni, next_b = (double)(b + 1) / no;
            if (b < no && (i == 0 || a >= ni || next_b <= next_a)) {
                pool_tri(p->indices, &count, pos, si + a % ni, so + b % no, so + (b + 1) % no, up);
                b++;
            } else {
                pool_tri(p->indices, &count, pos, si + a % ni, so + b % no, si + (a + 1) % ni, up);
                a++;
            }
        }
    }
    return count;
}

/* Neighbours from the top triangles, each pair once per direction (CSR in nbr_start, nbr).
   Returns 0 or -1 (out of memory). */
static int pool_neighbours(lava_mh_pool *p, uint32_t top_tris)
{
    size_t n = p->top_count;
    uint32_t *deg = p->nbr_start;
    uint32_t *pairs = malloc(6 * (size_t)top_tris * sizeof *pairs);
    if (!pairs)
        return -1;
    uint32_t np = 0;
    for (uint32_t t = 0; t < top_tris; t++)
        for (int e = 0; e < 3; e++) {
            uint32_t a = p->indices[3 * t + e], b = p->indices[3 * t + (e + 1) % 3];
            pairs[2 * np] = a;
            pairs[2 * np + 1] = b;
            np++;
        }
    /* Each interior edge appears twice (once per direction), a rim edge once: add both
       directions of every a -> b, skipping duplicates by a linear check (degree <= ~8). */
    uint32_t *list = p->nbr, stride = 12;
    uint32_t *tmpdeg = calloc(n, sizeof *tmpdeg), *tmplist = malloc(n * stride * sizeof *tmplist);
    if (!tmpdeg || !tmplist) {
        free(pairs);
        free(tmpdeg);
        free(tmplist);
        return -1;
    }
    for (uint32_t k = 0; k < np; k++)
        for (int dir = 0; dir < 2; dir++) {
            uint32_t a = pairs[2 * k + dir], b = pairs[2 * k + 1 - dir];
            int found = 0;
            for (uint32_t m = 0; m < tmpdeg[a]; m++)
                found |= tmplist[a * stride + m] == b;
            if (!found && tmpdeg[a] < stride)
                tmplist[a * stride + tmpdeg[a]++] = b;
        }
    deg[0] = 0;
    for (uint32_t k = 0; k < n; k++) {
        deg[k + 1] = deg[k] + tmpdeg[k];
        memcpy(list + deg[k], tmplist + k * stride, tmpdeg[k] * sizeof *list);
    }
    free(pairs);
    free(tmpdeg);
    free(tmplist);
    return 0;
}

/* The side rows along the glass (row 0 repeats the rim so the crease stays sharp) and the
   bottom disc, from index *count on. */
static void pool_side_and_bottom(lava_mh_pool *p, uint32_t *count_io)
{
    double *pos = p->pos;
    uint32_t rim = pool_ring_size(p->rings), rows = LAVA_MH_POOL_SIDE_ROWS, count = *count_io;
    const double down[3] = {0, -1, 0};
    uint32_t side = p->top_count;
    for (uint32_t r = 0; r <= rows; r++)
        for (uint32_t k = 0; k < rim; k++) {
            double th = 2.0 * LAVA_MH_PI * k / rim;
            double *x = pos + 3 * (side + r * rim + k);
            x[0] = cos(th);
            x[1] = 1.0 - (double)r / rows;
            x[2] = sin(th);
        }
    for (uint32_t r = 0; r < rows; r++)
        for (uint32_t k = 0; k < rim; k++) {
            uint32_t a = side + r * rim + k, b = side + r * rim + (k + 1) % rim;
            uint32_t c = a + rim, d = b + rim;
            double th = 2.0 * LAVA_MH_PI * (k + 0.5) / rim, out[3] = {cos(th), 0, sin(th)};
            pool_tri(p->indices, &count, pos, a, b, d, out);
            pool_tri(p->indices, &count, pos, a, d, c, out);
        }
    uint32_t centre = side + (rows + 1) * rim, ring = centre + 1;
    pos[3 * centre] = pos[3 * centre + 1] = pos[3 * centre + 2] = 0.0;
    for (uint32_t k = 0; k < rim; k++) {
        double th = 2.0 * LAVA_MH_PI * k / rim;
        pos[3 * (ring + k)] = cos(th);
        pos[3 * (ring + k) + 1] = 0.0;
        pos[3 * (ring + k) + 2] = sin(th);
    }
    for (uint32_t k = 0; k < rim; k++)
        pool_tri(p->indices, &count, pos, centre, ring + k, ring + (k + 1) % rim, down);
    *count_io = count;
}

int lava_mh_pool_alloc(lava_mh_pool *p, int rings)
{
    memset(p, 0, sizeof *p);
    if (rings < 1)
        return -1;
    p->rings = rings;
    p->top_count = 1u + 3u * (uint32_t)rings * (uint32_t)(rings + 1);
    uint32_t rim = pool_ring_size(rings), rows = LAVA_MH_POOL_SIDE_ROWS;
    p->vertex_count = p->top_count + (rows + 1) * rim + 1 + rim;
    uint32_t tris = 6u * (uint32_t)rings * (uint32_t)rings + 2 * rows * rim + rim;
    p->index_count = 3 * tris;
    size_t n = p->top_count;
    p->ring_start = calloc((size_t)rings + 2, sizeof *p->ring_start);
    p->u = calloc(n, sizeof *p->u);
    p->theta = calloc(n, sizeof *p->theta);
    p->cs = calloc(n, sizeof *p->cs);
    p->sn = calloc(n, sizeof *p->sn);
    p->heat_target = calloc(n, sizeof *p->heat_target);
    p->heat_decay = calloc(n, sizeof *p->heat_decay);
    p->heat_decay_melting = calloc(n, sizeof *p->heat_decay_melting);
    p->h = calloc(n, sizeof *p->h);
    p->w = calloc(n, sizeof *p->w);
    p->t = calloc(n, sizeof *p->t);
    p->h_rest = calloc(n, sizeof *p->h_rest);
    p->acc = calloc(n, sizeof *p->acc);
    p->tmp = calloc(n, sizeof *p->tmp);
    p->nbr_start = calloc(n + 1, sizeof *p->nbr_start);
    p->nbr = calloc(6 * n + 12, sizeof *p->nbr);
    p->indices = calloc(p->index_count, sizeof *p->indices);
    p->pos = calloc(3 * (size_t)p->vertex_count, sizeof *p->pos);
    if (!p->ring_start || !p->u || !p->theta || !p->cs || !p->sn || !p->heat_target ||
        !p->heat_decay || !p->heat_decay_melting || !p->h || !p->w || !p->t || !p->h_rest ||
        !p->acc || !p->tmp || !p->nbr_start || !p->nbr || !p->indices || !p->pos) {
        lava_mh_pool_free(p);
        return -1;
    }
    pool_columns(p);
    uint32_t count = pool_top(p);
    if (pool_neighbours(p, count / 3) != 0) {
        lava_mh_pool_free(p);
        return -1;
    }
    pool_side_and_bottom(p, &count);
    return count == p->index_count ? 0 : -1;
}

void lava_mh_pool_free(lava_mh_pool *p)
{
    free(p->ring_start);
    free(p->u);
    free(p->theta);
    free(p->cs);
    free(p->sn);
    free(p->heat_target);
    free(p->heat_decay);
    free(p->heat_decay_melting);
    free(p->h);
    free(p->w);
    free(p->t);
    free(p->h_rest);
    free(p->acc);
    free(p->tmp);
    free(p->nbr_start);
    free(p->nbr);
    free(p->indices);
    free(p->pos);
    memset(p, 0, sizeof *p);
}

/* Moves the whole surface and its rest shape up by dy (clamped to the glass). */
static void pool_shift(lava_sim *s, double dy)
{
    lava_mh_pool *p = &s->pool;
    double lo = LAVA_MH_WALL_MARGIN, hi = s->lamp.bottle.height - LAVA_MH_WALL_MARGIN;
    p->level += dy;
    for (uint32_t k = 0; k < p->top_count; k++) {
        p->h[k] = fmin(hi, fmax(lo, p->h[k] + dy));
        p->h_rest[k] += dy;
    }
}

/* One exact volume correction: the surface moves as a whole by the missing volume over the
   surface's area (wax is incompressible, so the pool's level follows its volume at once). */
static void pool_correct(lava_sim *s)
{
    lava_mh_pool *p = &s->pool;
    lava_mh_pool_mesh(s);
    double r = lava_mh_inner_radius(s, p->level);
    double area = LAVA_MH_PI * fmax(r * r, 1e-6);
    double dy = (p->volume_target - p->volume) / area;
    /* A large miss (a neck, a clamped surface) is closed over several steps, not at once. */
    double most = 0.05 * s->lamp.bottle.height;
    dy = dy > most ? most : dy < -most ? -most : dy;
    /* The mesh is not rebuilt after the shift: whatever reads it next (the next correction,
       a frame, the stats) rebuilds it first. */
    if (isfinite(dy) && dy != 0.0)
        pool_shift(s, dy);
}

/* Glass volume below height y, cm^3 (Simpson's rule over the radius polynomial). */
static double pool_glass_volume(const lava_sim *s, double y)
{
    const int n = 64;
    double sum = 0.0, h = y / n;
    for (int i = 0; i <= n; i++) {
        double r = lava_mh_inner_radius(s, i * h);
        sum += (i == 0 || i == n ? 1.0 : (i & 1) ? 4.0 : 2.0) * r * r;
    }
    return LAVA_MH_PI * sum * h / 3.0;
}

void lava_mh_pool_init(lava_sim *s, double volume)
{
    lava_mh_pool *p = &s->pool;
    p->volume_target = volume;
    /* The flat level holding `volume`: bisection (the glass volume grows with height; a
       fixed point could settle on a neck of the same radius higher up). */
    double lo = 0.0, hi = s->lamp.bottle.height;
    for (int it = 0; it < 60; it++) {
        double mid = 0.5 * (lo + hi);
        if (pool_glass_volume(s, mid) < volume)
            lo = mid;
        else
            hi = mid;
    }
    p->level = 0.5 * (lo + hi);
    double top = s->lamp.bottle.height * 0.9;
    p->level = fmin(fmax(p->level, LAVA_MH_WALL_MARGIN), top);
    for (uint32_t k = 0; k < p->top_count; k++) {
        p->h[k] = p->h_rest[k] = p->level;
        p->w[k] = 0.0;
        p->t[k] = lava_mh_liquid_t(s, 0.0);
    }
    p->ref_radius = lava_mh_inner_radius(s, p->level);
    /* Ripple coupling from the ripple speed over the ring spacing. */
    double dx = fmax(p->ref_radius / p->rings, 1e-3);
    p->wave = (LAVA_MH_POOL_WAVE / dx) * (LAVA_MH_POOL_WAVE / dx);
    /* The surface steps once per contact pass: keep it stable there (6 neighbours a column;
       only a glass narrower than a few mm would need this). */
    double limit = 2.0 * LAVA_MH_SAFETY / LAVA_MH_H_OUTER;
    p->wave = fmin(p->wave, (limit * limit - LAVA_MH_POOL_RESTORE) / 12.0);
    p->column_mass = LAVA_MH_PI * p->ref_radius * p->ref_radius / p->top_count *
                     LAVA_MH_POOL_LAYER;
    for (int it = 0; it < 8; it++)
        pool_correct(s);
    p->top_max = p->level;
}

/* Smooth 0..1 step of the wax's melt over its melting range. */
static double pool_melt(double t)
{
    double x = (t - (LAVA_MH_MELT_T - LAVA_MH_MELT_RANGE)) / (2.0 * LAVA_MH_MELT_RANGE);
    x = x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x;
    return x * x * (3.0 - 2.0 * x);
}

void lava_mh_pool_heat(lava_sim *s, double dt)
{
    lava_mh_pool *p = &s->pool;
    const double rate0 = LAVA_MH_BULB_RATE * s->param[LAVA_MHP_HEAT] * s->lamp.bulb_power /
                         LAVA_KIT_BULB_POWER;
    const double cool = s->param[LAVA_MHP_COOLING] * LAVA_MH_POOL_COOL;
    const double tl = lava_mh_liquid_t(s, 0.0);
    const double sig2 = s->bulb_sigma * s->bulb_sigma;
    /* Heating and its exact decay per column depend only on these: cached (the host's step
       is fixed, so this is computed once, not every step). */
    double key[4] = {rate0, cool, floor(p->ref_radius * 100.0 + 0.5) / 100.0, dt};
    if (memcmp(key, p->heat_key, sizeof key) != 0) {
        memcpy(p->heat_key, key, sizeof key);
        for (uint32_t k = 0; k < p->top_count; k++) {
            double rho = p->u[k] * key[2];
            double H = rate0 > 0.0 ? rate0 * exp(-rho * rho / sig2) : 0.0, rate = H + cool;
            p->heat_target[k] = rate > 0.0 ? (H + cool * tl) / rate : 0.0;
            p->heat_decay[k] = rate > 0.0 ? exp(-rate * dt) : 1.0;
            p->heat_decay_melting[k] =
                rate > 0.0 ? exp(-rate * dt / (1.0 + LAVA_MH_LATENT)) : 1.0;
        }
    }
    /* Inside the melting range the latent heat makes the pool's wax take 1 + LATENT times as
       long to change temperature: a cold pool melts through before the first blob rises. */
    const double melt_lo = LAVA_MH_MELT_T - LAVA_MH_MELT_RANGE;
    const double melt_hi = LAVA_MH_MELT_T + LAVA_MH_MELT_RANGE;
    for (uint32_t k = 0; k < p->top_count; k++) {
        double t = p->t[k];
        double decay = t > melt_lo && t < melt_hi ? p->heat_decay_melting[k] : p->heat_decay[k];
        p->t[k] = p->heat_target[k] + (t - p->heat_target[k]) * decay;
    }
    /* Conduction between neighbouring columns: a convex blend, so it stays in range. */
    double mix = 1.0 - exp(-LAVA_MH_POOL_CONDUCT * dt);
    for (uint32_t k = 0; k < p->top_count; k++) {
        double sum = 0.0;
        uint32_t d = p->nbr_start[k + 1] - p->nbr_start[k];
        for (uint32_t m = p->nbr_start[k]; m < p->nbr_start[k + 1]; m++)
            sum += p->t[p->nbr[m]];
        p->tmp[k] = d ? sum / d : p->t[k];
    }
    for (uint32_t k = 0; k < p->top_count; k++) {
        double t = p->t[k] + (p->tmp[k] - p->t[k]) * mix;
        p->t[k] = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
    }
    /* The rest shape: level plus a bulge where the wax is molten, none at the glass. */
    double r = lava_mh_inner_radius(s, p->level);
    p->ref_radius = r > 1e-3 ? r : 1e-3;
    double depth = p->volume_target / (LAVA_MH_PI * p->ref_radius * p->ref_radius);
    p->bulge_scale =
        fmin(LAVA_MH_POOL_BULGE * depth, LAVA_MH_POOL_BULGE_MAX * s->bottom_radius);
    for (uint32_t k = 0; k < p->top_count; k++) {
        double edge = 1.0 - p->u[k] * p->u[k];
        p->h_rest[k] = p->level + p->bulge_scale * pool_melt(p->t[k]) * edge * edge;
    }
}

void lava_mh_pool_substep(lava_sim *s, double h)
{
    lava_mh_pool *p = &s->pool;
    const double lo = LAVA_MH_WALL_MARGIN, hi = s->lamp.bottle.height - LAVA_MH_WALL_MARGIN;
    for (uint32_t k = 0; k < p->top_count; k++) {
        double lap = 0.0;
        for (uint32_t m = p->nbr_start[k]; m < p->nbr_start[k + 1]; m++)
            lap += p->h[p->nbr[m]] - p->h[k];
        p->acc[k] = p->wave * lap + LAVA_MH_POOL_RESTORE * (p->h_rest[k] - p->h[k]) -
                    LAVA_MH_POOL_DAMP * p->w[k];
    }
    double top = -INFINITY;
    for (uint32_t k = 0; k < p->top_count; k++) {
        p->w[k] += h * p->acc[k];
        if (p->w[k] > LAVA_MH_MAX_SPEED) p->w[k] = LAVA_MH_MAX_SPEED;
        if (p->w[k] < -LAVA_MH_MAX_SPEED) p->w[k] = -LAVA_MH_MAX_SPEED;
        p->h[k] += h * p->w[k];
        if (p->h[k] < lo || p->h[k] > hi) {
            p->h[k] = p->h[k] < lo ? lo : hi;
            p->w[k] = 0.0;
        }
        top = fmax(top, p->h[k]);
    }
    p->top_max = top;
}

/* Value weights of ring i at angle th (radians in [0, 2 pi)): up to two columns. */
static int pool_ring_weights(const lava_mh_pool *p, int i, double th, double f, uint32_t *col,
                             double *wt)
{
    if (i == 0) {
        col[0] = 0;
        wt[0] = f;
        return 1;
    }
    uint32_t n = pool_ring_size(i);
    double x = th / (2.0 * LAVA_MH_PI) * n;
    uint32_t k = (uint32_t)x;
    double g = x - k;
    k %= n;
    col[0] = p->ring_start[i] + k;
    col[1] = p->ring_start[i] + (k + 1) % n;
    wt[0] = f * (1.0 - g);
    wt[1] = f * g;
    return 2;
}

double lava_mh_pool_height(const lava_sim *s, double x, double z, uint32_t col[4],
                             double wt[4])
{
    const lava_mh_pool *p = &s->pool;
    double rho = sqrt(x * x + z * z), u = rho / p->ref_radius * p->rings;
    if (!(u >= 0.0))
        u = 0.0;
    int i = (int)u;
    double f = u - i;
    if (i >= p->rings) {
        i = p->rings - 1;
        f = 1.0;
    }
    double th = atan2(z, x);
    if (th < 0.0)
        th += 2.0 * LAVA_MH_PI;
    if (!(th >= 0.0 && th < 2.0 * LAVA_MH_PI))
        th = 0.0;
    for (int k = 0; k < 4; k++) {
        col[k] = 0;
        wt[k] = 0.0;
    }
    int a = pool_ring_weights(p, i, th, 1.0 - f, col, wt);
    pool_ring_weights(p, i + 1, th, f, col + a, wt + a);
    double hgt = 0.0;
    for (int k = 0; k < 4; k++)
        hgt += wt[k] * p->h[col[k]];
    return hgt;
}

void lava_mh_pool_mesh(lava_sim *s)
{
    lava_mh_pool *p = &s->pool;
    double *pos = p->pos;
    for (uint32_t k = 0; k < p->top_count; k++) {
        double r = p->u[k] * lava_mh_inner_radius(s, p->h[k]);
        pos[3 * k] = r * p->cs[k];
        pos[3 * k + 1] = p->h[k];
        pos[3 * k + 2] = r * p->sn[k];
    }
    uint32_t rim = pool_ring_size(p->rings), rows = LAVA_MH_POOL_SIDE_ROWS;
    uint32_t rim0 = p->ring_start[p->rings], side = p->top_count;
    for (uint32_t r = 0; r <= rows; r++)
        for (uint32_t k = 0; k < rim; k++) {
            double y = p->h[rim0 + k] * (1.0 - (double)r / rows);
            y = fmax(y, r == rows ? 0.0 : LAVA_MH_WALL_MARGIN);
            double R = lava_mh_inner_radius(s, y);
            double *x = pos + 3 * (side + r * rim + k);
            x[0] = R * p->cs[rim0 + k];
            x[1] = r == rows ? 0.0 : y;
            x[2] = R * p->sn[rim0 + k];
        }
    uint32_t centre = side + (rows + 1) * rim;
    pos[3 * centre] = pos[3 * centre + 1] = pos[3 * centre + 2] = 0.0;
    memcpy(pos + 3 * (centre + 1), pos + 3 * (side + rows * rim), 3 * rim * sizeof *pos);
    /* Volume and its centre by the divergence theorem (tetrahedra from the origin). */
    double v6 = 0.0, my = 0.0;
    for (uint32_t t = 0; t < p->index_count; t += 3) {
        const double *a = pos + 3 * p->indices[t], *b = pos + 3 * p->indices[t + 1],
                     *c = pos + 3 * p->indices[t + 2];
        double d = a[0] * (b[1] * c[2] - b[2] * c[1]) + a[1] * (b[2] * c[0] - b[0] * c[2]) +
                   a[2] * (b[0] * c[1] - b[1] * c[0]);
        v6 += d;
        my += d * (a[1] + b[1] + c[1]) / 4.0;
    }
    p->volume = v6 / 6.0;
    p->centroid_y = v6 != 0.0 ? my / v6 : p->level * 0.5;
}

void lava_mh_pool_volume_fix(lava_sim *s) { pool_correct(s); }

void lava_mh_pool_drain(lava_sim *s, double x, double z, double radius, double rate, double dt)
{
    lava_mh_pool *p = &s->pool;
    if (!(radius > 0.0) || !(rate > 0.0))
        return;
    double tl = lava_mh_liquid_t(s, 0.0);
    for (uint32_t k = 0; k < p->top_count; k++) {
        double r = p->u[k] * p->ref_radius;
        double dx = r * p->cs[k] - x, dz = r * p->sn[k] - z;
        double d = sqrt(dx * dx + dz * dz);
        if (d >= radius)
            continue;
        double f = 1.0 - exp(-rate * dt * (1.0 - d / radius));
        if (p->t[k] > tl)
            p->t[k] += (tl - p->t[k]) * f;
    }
}

double lava_mh_pool_centre_temperature(const lava_sim *s, double radius)
{
    const lava_mh_pool *p = &s->pool;
    double sum = 0.0;
    uint32_t n = 0;
    for (uint32_t k = 0; k < p->top_count; k++)
        if (p->u[k] * p->ref_radius <= radius || k == 0) {
            sum += p->t[k];
            n++;
        }
    return sum / n;
}
