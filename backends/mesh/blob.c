/* Mesh backend: one blob's slot, rates and stable step, heat and buoyancy, and containment in
   the glass and on the pool (its substep's forces are forces.c's). */
#include "sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

int lava_mh_blob_alloc(lava_mh_blob *b, const lava_mh_template *t)
{
    memset(b, 0, sizeof *b);
    size_t n = t->vertex_count;
    b->p = calloc(3 * n, sizeof *b->p);
    b->v = calloc(3 * n, sizeof *b->v);
    b->g = calloc(3 * n, sizeof *b->g);
    b->t = calloc(n, sizeof *b->t);
    b->buoy = calloc(n, sizeof *b->buoy);
    if (!b->p || !b->v || !b->g || !b->t || !b->buoy) {
        lava_mh_blob_free(b);
        return -1;
    }
    return 0;
}

void lava_mh_blob_free(lava_mh_blob *b)
{
    free(b->p);
    free(b->v);
    free(b->g);
    free(b->t);
    free(b->buoy);
    memset(b, 0, sizeof *b);
}

double lava_mh_blob_radius(const lava_sim *s, const lava_mh_blob *b)
{
    (void)s;
    return b->radius_full * cbrt(b->fill > 0.0 ? b->fill : 0.0);
}

void lava_mh_blob_place(lava_sim *s, lava_mh_blob *b, const double centre[3])
{
    const lava_mh_template *t = &s->tpl;
    double r = lava_mh_blob_radius(s, b);
    for (uint32_t i = 0; i < t->vertex_count; i++)
        for (int c = 0; c < 3; c++) {
            b->p[3 * i + c] = centre[c] + r * t->rest[3 * i + c];
            b->v[3 * i + c] = 0.0;
        }
    b->q[0] = 1.0;
    b->q[1] = b->q[2] = b->q[3] = 0.0;
    memcpy(b->centre, centre, sizeof b->centre);
    memset(b->vmean, 0, sizeof b->vmean);
    for (int c = 0; c < 3; c++) {
        b->bmin[c] = centre[c] - r;
        b->bmax[c] = centre[c] + r;
    }
    b->volume = r * r * r * t->unit_volume;
}

/* Largest stable symplectic-Euler step for x'' = -w2 x - lambda x': h^2 w2 + 2 h lambda <= 4. */
static double blob_stable_step(double w2, double lambda)
{
    if (w2 <= 0.0)
        return lambda > 0.0 ? 2.0 / lambda : INFINITY;
    return (-lambda + sqrt(lambda * lambda + 4.0 * w2)) / w2;
}

/* Stiffest rates a substep must resolve, with every stiffness scaled by `share` (<= 1). Damping is
   applied as exact decays and pairwise velocity blends (see integrate), so only the springs,
   the pressure, the shape limiter and the tether limit the substep. */
static double blob_limit(const lava_sim *s, double share)
{
    /* Gershgorin: a vertex has at most 6 edges, each adding twice its stiffness (the mesh's
       true top mode is 9/12 of this). Pressure is rank one (3 kp) plus the turning of its
       push as faces tilt (about kp more at the strains it meets). */
    double w2 = share * (12.0 * (s->k_edge + s->k_dir) + 4.0 * s->k_pressure + LAVA_MH_TETHER +
                         LAVA_MH_SHAPE_STIFFNESS);
    return LAVA_MH_SAFETY * blob_stable_step(w2, LAVA_MH_FORM_DRAG);
}

void lava_mh_derive(lava_sim *s)
{
    /* Springs act on edges of rest length R * mean_edge; scaling by 1/mean_edge^2 makes the
       waves' speed over the blob, and so its look, the same at every level. */
    double scale = 1.0 / (s->tpl.mean_edge * s->tpl.mean_edge);
    s->k_edge = s->param[LAVA_MHP_EDGE_STIFFNESS] * scale;
    s->k_dir = s->param[LAVA_MHP_DIRECTION_STIFFNESS] * scale;
    s->k_damp = s->param[LAVA_MHP_DAMPING] * scale;
    s->k_pressure = s->param[LAVA_MHP_PRESSURE];
    s->clamp_share = 1.0;
    s->stable_h = blob_limit(s, 1.0);
}

double lava_mh_clamp_share(const lava_sim *s, double h)
{
    if (blob_limit(s, 1.0) >= h)
        return 1.0;
    double lo = 0.0, hi = 1.0;
    for (int i = 0; i < 40; i++) {
        double mid = 0.5 * (lo + hi);
        if (blob_limit(s, mid) >= h)
            lo = mid;
        else
            hi = mid;
    }
    return lo;
}

/* Bulb heating rate at a point, 1/s. */
static double blob_heating(const lava_sim *s, double x, double y, double z)
{
    double rate = LAVA_MH_BULB_RATE * s->param[LAVA_MHP_HEAT] * s->lamp.bulb_power /
                  LAVA_KIT_BULB_POWER;
    if (rate <= 0.0)
        return 0.0;
    double rho2 = (x * x + z * z) / (s->bulb_sigma * s->bulb_sigma);
    /* Gaussian in height too: the bulb warms the bottom, not the liquid a blob floats in
       (a smooth tail there would let a blob hover where heating meets cooling). */
    double z2 = (y > 0.0 ? y * y : 0.0) / (s->bulb_reach * s->bulb_reach);
    return rho2 + z2 > 40.0 ? 0.0 : rate * exp(-rho2 - z2);
}

/* Buoyancy of wax at temperature t, cm/s^2 (up positive). */
static double blob_buoyancy(double t)
{
    double x = (t - (LAVA_MH_MELT_T - LAVA_MH_MELT_RANGE)) / (2.0 * LAVA_MH_MELT_RANGE);
    x = x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x;
    double rho = LAVA_KIT_RHO_COLD - LAVA_KIT_EXPANSION * x * x * (3.0 - 2.0 * x);
    return LAVA_KIT_GRAVITY * (1.0 / rho - 1.0);
}

void lava_mh_blob_heat(lava_sim *s, lava_mh_blob *b, double dt)
{
    const uint32_t n = s->tpl.vertex_count;
    const double cool = s->param[LAVA_MHP_COOLING];
    double mean = 0.0, cool_decay = exp(-cool * dt);
    for (uint32_t i = 0; i < n; i++) {
        const double *p = b->p + 3 * i;
        /* dT/dt = H (1 - T) + C (Tl - T), solved exactly over dt: bounded for any rates. */
        double H = blob_heating(s, p[0], p[1], p[2]);
        double rate = H + cool, t = b->t[i];
        if (rate > 0.0) {
            double target = (H + cool * lava_mh_liquid_t(s, p[1])) / rate;
            t = target + (t - target) * (H > 0.0 ? exp(-rate * dt) : cool_decay);
        }
        b->t[i] = t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t;
        mean += b->t[i];
    }
    mean /= n;
    double mix = 1.0 - exp(-LAVA_MH_MIX * dt);
    /* Wax melting into the pool is the pool's: nothing of its own lifts it out, so its anchor
       takes it under the surface (warmed there, it would float on top to the end). */
    const int melting = b->state == LAVA_MH_ABSORBING;
    for (uint32_t i = 0; i < n; i++) {
        b->t[i] += (mean - b->t[i]) * mix;
        b->buoy[i] = melting ? 0.0 : blob_buoyancy(b->t[i]);
    }
}


void lava_mh_glass_bounds(lava_sim *s)
{
    /* Per band: the smaller radius at its two ends, less the most the radius can change
       over half a band (|dr/dy| <= sum i |c_i| / height, as t = y / height is in [0, 1]),
       less the wall margin: no point of the band has a smaller inner radius. */
    const lava_bottle *bot = &s->lamp.bottle;
    double slope = 0.0;
    for (int i = 1; i <= bot->degree; i++)
        slope += i * fabs(bot->coeff[i]);
    slope /= bot->height;
    const double band = bot->height / LAVA_MH_GLASS_BINS;
    const double safe = bot->min_radius - LAVA_MH_WALL_MARGIN;
    const double safe2 = safe > 0.0 ? safe * safe : 0.0;
    s->glass_bin_scale = LAVA_MH_GLASS_BINS / bot->height;
    for (int k = 0; k < LAVA_MH_GLASS_BINS; k++) {
        double r0 = lava_bottle_radius(bot, k * band), r1 = lava_bottle_radius(bot, (k + 1) * band);
        double lo = fmin(r0, r1) - 0.5 * slope * band - LAVA_MH_WALL_MARGIN;
        lo -= 1e-9 * (fabs(lo) + 1.0); /* rounding in the exact test */
        /* Never below the narrowest radius, the bound the test had before the bands. */
        s->glass_lo2[k] = fmax(lo > 0.0 ? lo * lo : 0.0, safe2);
    }
}

void lava_mh_blob_contain(lava_sim *s, lava_mh_blob *b, double h)
{
    const uint32_t n = s->tpl.vertex_count;
    const lava_bottle *bot = &s->lamp.bottle;
    const double m = LAVA_MH_WALL_MARGIN, top = bot->height - m;
    const double r = lava_mh_blob_radius(s, b);
    const double cap = fmax(LAVA_MH_PUSH_CAP * r * s->tpl.mean_edge, 0.02);
    const double slip = exp(-LAVA_MH_FRICTION * h);
    const double share_heat = 1.0 - exp(-LAVA_MH_CONTACT_HEAT * h);
    const double vmass = b->volume_full * b->fill / n;
    const double bin_scale = s->glass_bin_scale, last_bin = LAVA_MH_GLASS_BINS - 1;
    lava_mh_pool *pool = &s->pool;
    const double pool_top = pool->top_max + m;
    /* The box in registers (min/max of the same values: the same box). */
    double lo0 = INFINITY, lo1 = INFINITY, lo2 = INFINITY;
    double hi0 = -INFINITY, hi1 = -INFINITY, hi2 = -INFINITY;
    for (uint32_t i = 0; i < n; i++) {
        double *x = b->p + 3 * i, *v = b->v + 3 * i;
        /* The pool's surface: pushed up, the pool pushed down in return (ripples). */
        if (b->pool_contact && x[1] < pool_top) {
            uint32_t col[4];
            double wt[4];
            double hs = lava_mh_pool_height(s, x[0], x[2], col, wt) + m;
            double depth = hs - x[1];
            if (depth > 0.0) {
                x[1] += depth < cap ? depth : cap;
                double ws = 0.0;
                for (int k = 0; k < 4; k++)
                    ws += wt[k] * pool->w[col[k]];
                if (v[1] < ws) {
                    double dv = ws - v[1];
                    v[1] = ws;
                    double react = dv * vmass / pool->column_mass;
                    for (int k = 0; k < 4; k++)
                        pool->w[col[k]] -= wt[k] * react;
                }
                v[0] *= slip;
                v[2] *= slip;
                /* Touching the pool shares heat with it (a landed blob warms on a hot pool). */
                double tp = 0.0;
                for (int k = 0; k < 4; k++)
                    tp += wt[k] * pool->t[col[k]];
                b->t[i] += (tp - b->t[i]) * share_heat;
                b->pool_touch++;
            }
        }
        if (x[1] < m) {
            x[1] = m;
            if (v[1] < 0.0) v[1] = 0.0;
        } else if (x[1] > top) {
            x[1] = top;
            if (v[1] > 0.0) v[1] = 0.0;
        }
        /* The glass: exact only beyond its radius bound at this height (its band's). */
        double r2 = x[0] * x[0] + x[2] * x[2], fb = x[1] * bin_scale;
        fb = fb > 0.0 ? fb : 0.0; /* also for NaN: repaired later, never a bad index */
        fb = fb < last_bin ? fb : last_bin;
        if (r2 > s->glass_lo2[(int)fb]) {
            double R = lava_mh_inner_radius(s, x[1]);
            if (r2 > R * R) {
                double rr = sqrt(r2), f = R / rr;
                x[0] *= f;
                x[2] *= f;
                double vr = (v[0] * x[0] + v[2] * x[2]) / (R > 0.0 ? R : 1.0);
                if (vr > 0.0 && R > 0.0) {
                    v[0] -= vr * x[0] / R;
                    v[2] -= vr * x[2] / R;
                }
            }
        }
        /* Contacts may have added speed: the clamp holds after them too. */
        double s2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        if (s2 > LAVA_MH_MAX_SPEED * LAVA_MH_MAX_SPEED) {
            double f = LAVA_MH_MAX_SPEED / sqrt(s2);
            v[0] *= f; v[1] *= f; v[2] *= f;
        }
        lo0 = x[0] < lo0 ? x[0] : lo0;
        lo1 = x[1] < lo1 ? x[1] : lo1;
        lo2 = x[2] < lo2 ? x[2] : lo2;
        hi0 = x[0] > hi0 ? x[0] : hi0;
        hi1 = x[1] > hi1 ? x[1] : hi1;
        hi2 = x[2] > hi2 ? x[2] : hi2;
    }
    b->bmin[0] = lo0; b->bmin[1] = lo1; b->bmin[2] = lo2;
    b->bmax[0] = hi0; b->bmax[1] = hi1; b->bmax[2] = hi2;
}

int lava_mh_blob_finite(const lava_sim *s, const lava_mh_blob *b)
{
    /* x * 0 is (+-)0 for a finite x and NaN otherwise; sums of those in several chains keep
       the loop free of one long dependency chain and, unlike a sum of the values, can never
       overflow. */
    const uint32_t n3 = 3 * s->tpl.vertex_count, n = s->tpl.vertex_count;
    const double *p = b->p, *v = b->v, *t = b->t;
    uint32_t i = 0;
    double z = 0.0;
#ifdef __SSE2__
    const __m128d zero = _mm_setzero_pd();
    __m128d z0 = zero, z1 = zero, z2 = zero, z3 = zero;
    for (; i + 4 <= n3; i += 4) {
        z0 = _mm_add_pd(z0, _mm_mul_pd(_mm_loadu_pd(p + i), zero));
        z1 = _mm_add_pd(z1, _mm_mul_pd(_mm_loadu_pd(p + i + 2), zero));
        z2 = _mm_add_pd(z2, _mm_mul_pd(_mm_loadu_pd(v + i), zero));
        z3 = _mm_add_pd(z3, _mm_mul_pd(_mm_loadu_pd(v + i + 2), zero));
    }
    __m128d zs = _mm_add_pd(_mm_add_pd(z0, z1), _mm_add_pd(z2, z3));
    z = _mm_cvtsd_f64(zs) + _mm_cvtsd_f64(_mm_unpackhi_pd(zs, zs));
#endif
    double z1s = 0.0;
    for (; i < n3; i++)
        z += (p[i] + v[i]) * 0.0;
    for (i = 0; i < n; i++)
        z1s += t[i] * 0.0;
    return z + z1s == 0.0 && isfinite(b->q[0]) && isfinite(b->fill);
}
