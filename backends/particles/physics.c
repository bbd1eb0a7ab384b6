/* Particle backend physics: the substep pipeline (cell list, bond and contact pairs, buoyancy
   and drag, elastic collisions, motion, separation, walls, heat) and the stable step. */
#include "sim.h"
#include "collide.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#if defined(__SSE2__) && !defined(LAVA_PT_SCALAR)
#include <emmintrin.h>
#define LAVA_PT_SSE 1
#endif

/* ---- Derived quantities --------------------------------------------------------------------- */

/* Tapered bond law per unit strength at distance r (L = 1): ((1/r)^2 - (1/r)^4) * w(r). */
static double bond_law(double r, double taper, double cutoff)
{
    if (r >= cutoff)
        return 0.0;
    double re = r < LAVA_PT_R_MIN ? LAVA_PT_R_MIN : r;
    double s2 = 1.0 / (re * re);
    double f = s2 - s2 * s2;
    if (r > taper) {
        double u = (r - taper) / (cutoff - taper);
        f *= 1.0 - u * u * (3.0 - 2.0 * u);
    }
    return f;
}

/* Nearest-neighbour distance / L at which an fcc lattice of bonded particles is at zero
   pressure (the virial sum of r * F(r) over its neighbours vanishes): the relaxed pool. */
static double fcc_relaxed_ratio(void)
{
    static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    double lo = LAVA_PT_R_MIN, hi = 1.0;
    for (int it = 0; it < 60; it++) {
        double a = 0.5 * (lo + hi), cube = a * sqrt(2.0), virial = 0.0;
        for (int i = -3; i <= 3; i++)
            for (int j = -3; j <= 3; j++)
                for (int k = -3; k <= 3; k++)
                    for (int q = 0; q < 4; q++) {
                        double px = (i + basis[q][0]) * cube, py = (j + basis[q][1]) * cube;
                        double pz = (k + basis[q][2]) * cube;
                        double r = sqrt(px * px + py * py + pz * pz);
                        if (r > 0.0)
                            virial += r * bond_law(r, LAVA_PT_TAPER, LAVA_PT_CUTOFF);
                    }
        /* Net attraction (virial > 0) means the lattice would shrink: the root is below. */
        if (virial > 0.0)
            hi = a;
        else
            lo = a;
    }
    return 0.5 * (lo + hi);
}

int lava_pt_grid_lay(lava_sim *s, double range)
{
    const lava_bottle *b = &s->lamp.bottle;
    double r = b->max_radius + range, lo[3] = {-r, -range, -r};
    double hi[3] = {r, b->height + range, r};
    if (lava_pt_grid_reserve(&s->grid, s->n) != 0)
        return -1;
    s->nbr_valid = 0;
    return lava_pt_grid_setup(&s->grid, lo, hi, range, 4u * s->n + 1024u);
}

static double bottle_slope(const lava_bottle *b, double y);

/* wall_clear2: per band, the smallest inner radius sampled over it less what the glass can
   narrow between samples (steepest sampled slope x sample spacing, plus a margin for the
   curvature), less the particle radius, shrunk like contain()'s bound. */
static void wall_bands(lava_sim *s)
{
    const lava_bottle *b = &s->lamp.bottle;
    const int samples = 16;
    double dy = b->height / (LAVA_PT_WALL_BANDS * samples);
    s->wall_band_scale = LAVA_PT_WALL_BANDS / b->height;
    for (int k = 0; k < LAVA_PT_WALL_BANDS; k++) {
        double rmin = INFINITY, slope = 0.0;
        for (int q = 0; q <= samples; q++) {
            double y = (k * samples + q) * dy;
            rmin = fmin(rmin, lava_bottle_radius(b, y));
            slope = fmax(slope, fabs(bottle_slope(b, y)));
        }
        double r = (rmin - slope * dy - 1e-4 * b->max_radius - s->radius) * (1.0 - 1e-6);
        s->wall_clear2[k] = isfinite(r) && r > 0.0 ? r * r : -1.0;
    }
}

void lava_pt_derive(lava_sim *s)
{
    if (!(s->lattice_ratio > 0.0))
        s->lattice_ratio = fcc_relaxed_ratio();
    double volume = s->lamp.wax_volume;
    s->spacing = cbrt(volume / (double)s->n);
    /* bond_length 1 is the length whose relaxed fcc lattice holds exactly the wax volume:
       fcc volume per particle a^3 / sqrt(2) = h^3, i.e. a = 2^(1/6) h. */
    s->bond_length = s->param[LAVA_PTP_BOND_LENGTH] * pow(2.0, 1.0 / 6.0) * s->spacing /
                     s->lattice_ratio;
    s->cutoff = LAVA_PT_CUTOFF * s->bond_length;
    s->taper = LAVA_PT_TAPER * s->bond_length;
    s->split = s->param[LAVA_PTP_SPLIT_DISTANCE] * s->bond_length;
    s->radius = LAVA_PT_RADIUS * s->spacing;
    s->contact = 2.0 * s->radius;
    s->skin = LAVA_PT_SKIN * fmax(s->cutoff, s->contact);
    /* Resolution corrections, fitted by the benchmark (docs/backend-particles.md): a bond
       law whose range is the spacing gives coarse wax more surface energy (~ B h) and blobs
       that rise faster, so medium's pool lifted whole into a tower for minutes at a time. */
    double coarseness = s->spacing / LAVA_PT_REFERENCE_SPACING;
    s->bond_accel = s->param[LAVA_PTP_BOND_STRENGTH] / s->spacing *
                    pow(coarseness, -LAVA_PT_COHESION_EXPONENT);
    s->drag_scale = pow(coarseness, LAVA_PT_DRAG_EXPONENT);
    /* What the liquid does to a blob (drag, cooling) acts through its surface: per exposed
       particle it scales as area / mass ~ 1 / spacing, so blobs behave alike at any count. */
    s->surface_scale = LAVA_PT_SURFACE_DEPTH / s->spacing;

    /* Stiffness of one bond at rest: d/dr of B/m ((r/L)^-2 - (r/L)^-4) at r = L is 2 (B/m) / L.
       z such springs per particle give omega_max^2 <= 2 z k/m (Gershgorin), and symplectic
       Euler is stable for omega dt < 2: dt < 2 / sqrt(2 z k/m). */
    double k = 2.0 * s->bond_accel / s->bond_length;
    double omega = sqrt(2.0 * LAVA_PT_COORDINATION * k);
    s->stable_dt = omega > 0.0 ? LAVA_PT_SAFETY * 2.0 / omega : 0.01;
    if (s->stable_dt > 0.01)
        s->stable_dt = 0.01;
    s->damping = LAVA_PT_DAMPING * 2.0 * sqrt(k);

    wall_bands(s);

    double r0 = lava_bottle_radius(&s->lamp.bottle, 0.0);
    s->bulb_sigma = LAVA_PT_BULB_SPREAD * (r0 > 0.0 ? r0 : s->lamp.bottle.max_radius);
    if (!(s->bulb_sigma > 0.0))
        s->bulb_sigma = 1.0;
    /* The heated region reaches up through the pool: its depth is that of the wax spread
       over the glass bottom. */
    double r0sq = r0 > 0.0 ? r0 * r0 : s->lamp.bottle.max_radius * s->lamp.bottle.max_radius;
    s->bulb_depth = LAVA_PT_BULB_DEPTH * s->lamp.wax_volume / (3.14159265358979 * r0sq);
    if (!(s->bulb_depth > 0.5 * s->spacing))
        s->bulb_depth = 0.5 * s->spacing;
}

/* ---- Walls ------------------------------------------------------------------------------------ */

/* dr/dy of the glass at height y. */
static double bottle_slope(const lava_bottle *b, double y)
{
    if (!(b->height > 0.0))
        return 0.0;
    double t = y / b->height;
    if (t < 0.0) t = 0.0;
    if (t > 1.0) t = 1.0;
    double d = 0.0;
    for (int i = b->degree; i >= 1; i--)
        d = d * t + i * b->coeff[i];
    return d / b->height;
}

void lava_pt_contain(lava_sim *s, uint32_t i)
{
    const lava_bottle *b = &s->lamp.bottle;
    const double e = LAVA_PT_RESTITUTION, rp = s->radius;
    double x = s->x[i], y = s->y[i], z = s->z[i];
    double vx = s->vx[i], vy = s->vy[i], vz = s->vz[i];
    if (!isfinite(x) || !isfinite(y) || !isfinite(z) || !isfinite(vx) || !isfinite(vy) ||
        !isfinite(vz)) {
        s->non_finite_found++;
        x = z = 0.0;
        y = rp;
        vx = vy = vz = 0.0;
    }
    double ylo = rp, yhi = b->height - rp;
    if (yhi < ylo)
        ylo = yhi = 0.5 * b->height;
    if (y < ylo) {
        y = ylo;
        if (vy < 0.0)
            vy = -e * vy;
    } else if (y > yhi) {
        y = yhi;
        if (vy > 0.0)
            vy = -e * vy;
    }
    /* A little inside r(y) - rp, so float rounding cannot put the centre on the line. */
    double R = (lava_bottle_radius(b, y) - rp) * (1.0 - 1e-6);
    if (R < 0.0)
        R = 0.0;
    double rho2 = x * x + z * z;
    if (rho2 > R * R) {
        double rho = sqrt(rho2), k = R / rho;
        double n[3] = {x / rho, -bottle_slope(b, y), z / rho};
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        x *= k;
        z *= k;
        double vn = (vx * n[0] + vy * n[1] + vz * n[2]) / len;
        if (vn > 0.0) {
            double j = (1.0 + e) * vn / len;
            vx -= j * n[0];
            vy -= j * n[1];
            vz -= j * n[2];
        }
    }
    s->x[i] = (float)x;
    s->y[i] = (float)y;
    s->z[i] = (float)z;
    s->vx[i] = (float)vx;
    s->vy[i] = (float)vy;
    s->vz[i] = (float)vz;
}

/* The exposure a particle's drag and cooling are weighted by: 1 - bonded neighbours / 12 is
   part bulk, part surface. Molten wax inside a blob is disordered, so even there it has fewer
   than 12 bonded neighbours (the mean exposure of hot wax is 0.40 at 1500 particles and 0.27 at
   10000; as the surface layer holds a share ~ h of the particles, that is 0.12 inside plus a
   surface part). The bulk part acts on every particle alike: volumetric, not scaled. Only the
   excess over it is the surface, which per exposed particle acts through an area ~ h^2 on a
   mass ~ h^3, so it is scaled by SURFACE_DEPTH / h (`skin`). Scaling all of it (as before)
   multiplied a volumetric term by 1/h: at 10000 particles hot wax cooled and was dragged about
   20 % more than at 1500, and the lamp went sluggish. */
static inline float exposure_weight(float nb, float skin)
{
    const float bulk = (float)LAVA_PT_EXPOSURE_BULK;
    float e = 1.0f - nb * (float)(1.0 / LAVA_PT_NEIGHBOURS_FULL);
    e = e < 0.0f ? 0.0f : e;
    return e <= bulk ? e : bulk + (e - bulk) * skin;
}

/* ---- Substep stages ------------------------------------------------------------------------- */

typedef struct pair_ctx {
    const lava_pt_body *restrict body;
    lava_pt_acc *restrict acc;
    float reach2, cut2, contact2, taper, inv_taper_span, length, rmin2, inv_rmin2, tiny, tiny2;
    float expansion, softening, bond, damping, conduction;
} pair_ctx;

/* Particle i's values and sums while its pairs are summed. */
typedef struct pair_i {
    float x, y, z, vx, vy, vz, t;
    uint32_t blob, index;
    float ax, ay, az, heat, nb;
} pair_i;

static void add_contact(lava_sim *s, uint32_t i, uint32_t j)
{
    if (s->contact_count == s->contact_cap) {
        uint32_t hard = LAVA_PT_CONTACTS_PER_PARTICLE * s->n + 64u;
        if (s->contact_cap >= hard)
            return; /* pathological packing: the rest go unresolved this substep */
        uint32_t cap = s->contact_cap ? 2 * s->contact_cap : 1024u;
        if (cap > hard)
            cap = hard;
        uint32_t *c = realloc(s->contacts, (size_t)cap * 2 * sizeof *c);
        if (!c)
            return;
        s->contacts = c;
        s->contact_cap = cap;
    }
    s->contacts[2 * s->contact_count] = i;
    s->contacts[2 * s->contact_count + 1] = j;
    s->contact_count++;
}

#define LAVA_PT_INLINE static inline __attribute__((always_inline))

LAVA_PT_INLINE void pair_load(const pair_ctx *c, uint32_t i, pair_i *a)
{
    const lava_pt_body *b = &c->body[i];
    *a = (pair_i){b->x, b->y, b->z, b->vx, b->vy, b->vz, b->t, b->blob, i,
                  0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
}

LAVA_PT_INLINE void pair_store(const pair_ctx *c, const pair_i *a)
{
    lava_pt_acc *o = &c->acc[a->index];
    o->ax += a->ax;
    o->ay += a->ay;
    o->az += a->az;
    o->heat += a->heat;
    o->nb += a->nb;
}

/* One pair (i, j): bond force, dashpot and heat flow within a blob; a contact between blobs.
   i's sums go to a, j's straight to the arrays. */
LAVA_PT_INLINE void pair_one(lava_sim *s, const pair_ctx *c, pair_i *a, uint32_t j)
{
    const lava_pt_body *b = &c->body[j];
    float dx = b->x - a->x, dy = b->y - a->y, dz = b->z - a->z;
    float r2 = dx * dx + dy * dy + dz * dz;
    /* Beyond both the bond cutoff and contact nothing happens: the commonest case (the
       list's skin), decided first. */
    if (r2 >= c->reach2)
        return;
    if (b->blob != a->blob) {
        if (r2 < c->contact2)
            add_contact(s, a->index, j);
        return;
    }
    if (r2 >= c->cut2)
        return;
    /* Branch-free from here: pairs beyond the cutoff get weight 0 (the list holds a few). */
    float inv_r, nx, ny, nz;
    if (r2 > c->tiny2) {
        inv_r = 1.0f / sqrtf(r2);
        nx = dx * inv_r;
        ny = dy * inv_r;
        nz = dz * inv_r;
    } else {
        double n[3];
        lava_pt_collide_fallback_normal(a->index, j, n);
        nx = (float)n[0];
        ny = (float)n[1];
        nz = (float)n[2];
        inv_r = 1.0f / c->tiny;
        r2 = 0.0f;
    }
    float r = r2 * inv_r;
    /* Hot wax expands: the rest length grows with the pair's mean temperature. */
    float tsum = a->t + b->t;
    float len = c->length * (1.0f + c->expansion * tsum);
    float len2 = len * len;
    /* (L/r)^2, with r held at no less than R_MIN * L. */
    float q2 = r2 > c->rmin2 * len2 ? len2 * inv_r * inv_r : c->inv_rmin2;
    float u = (r - c->taper) * c->inv_taper_span;
    u = u < 0.0f ? 0.0f : u > 1.0f ? 1.0f : u;
    float w = 1.0f - u * u * (3.0f - 2.0f * u);
    float dv = (b->vx - a->vx) * nx + (b->vy - a->vy) * ny + (b->vz - a->vz) * nz;
    /* Molten wax holds together less: the attraction (r > L) weakens with the pair's
       temperature, while the repulsion that keeps wax from being squeezed does not. */
    float law = q2 - q2 * q2;
    if (law > 0.0f)
        law *= 1.0f - c->softening * tsum;
    float f = (c->bond * law + c->damping * dv) * w; /* > 0 pulls together */
    a->ax += f * nx;
    a->ay += f * ny;
    a->az += f * nz;
    lava_pt_acc *o = &c->acc[j];
    o->ax -= f * nx;
    o->ay -= f * ny;
    o->az -= f * nz;
    float flow = c->conduction * w * (b->t - a->t);
    a->heat += flow;
    o->heat -= flow;
    a->nb += w;
    o->nb += w;
}

#ifdef LAVA_PT_SSE
/* Four list entries of particle a at once (SSE): the same arithmetic as pair_one lane by
   lane, a's sums kept per lane (summed once at the end), j's added in list order. A block
   with a pair closer than `tiny` goes through pair_one. */
static inline __m128 pp_sel(__m128 m, __m128 v)
{
    return _mm_and_ps(m, v);
}

LAVA_PT_INLINE void pair_four(lava_sim *s, const pair_ctx *c, pair_i *a, __m128 sum[5],
                              const uint32_t *js)
{
    const lava_pt_body *b[4] = {&c->body[js[0]], &c->body[js[1]], &c->body[js[2]],
                              &c->body[js[3]]};
    /* Each record is x y z blob | vx vy vz t: two 4-wide loads, then a transpose. */
    __m128 p0 = _mm_loadu_ps(&b[0]->x), p1 = _mm_loadu_ps(&b[1]->x),
           p2 = _mm_loadu_ps(&b[2]->x), p3 = _mm_loadu_ps(&b[3]->x);
    __m128 v0 = _mm_loadu_ps(&b[0]->vx), v1 = _mm_loadu_ps(&b[1]->vx),
           v2 = _mm_loadu_ps(&b[2]->vx), v3 = _mm_loadu_ps(&b[3]->vx);
    _MM_TRANSPOSE4_PS(p0, p1, p2, p3); /* bx, by, bz, blob bits */
    _MM_TRANSPOSE4_PS(v0, v1, v2, v3); /* bvx, bvy, bvz, bt */
    __m128 dx = _mm_sub_ps(p0, _mm_set1_ps(a->x)), dy = _mm_sub_ps(p1, _mm_set1_ps(a->y)),
           dz = _mm_sub_ps(p2, _mm_set1_ps(a->z));
    __m128 r2 = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dx, dx), _mm_mul_ps(dy, dy)),
                           _mm_mul_ps(dz, dz));
    __m128 reach = _mm_cmplt_ps(r2, _mm_set1_ps(c->reach2));
    if (_mm_movemask_ps(reach) == 0)
        return;
    __m128 same = _mm_castsi128_ps(
        _mm_cmpeq_epi32(_mm_castps_si128(p3), _mm_set1_epi32((int32_t)a->blob)));
    __m128 bond = _mm_and_ps(same, _mm_cmplt_ps(r2, _mm_set1_ps(c->cut2)));
    int bonds = _mm_movemask_ps(bond);
    if (_mm_movemask_ps(_mm_and_ps(bond, _mm_cmple_ps(r2, _mm_set1_ps(c->tiny2))))) {
        for (int l = 0; l < 4; l++)
            pair_one(s, c, a, js[l]);
        return;
    }
    int touch = _mm_movemask_ps(_mm_andnot_ps(same, _mm_and_ps(reach,
                                _mm_cmplt_ps(r2, _mm_set1_ps(c->contact2)))));
    if (touch)
        for (int l = 0; l < 4; l++)
            if (touch & (1 << l))
                add_contact(s, a->index, js[l]);
    if (!bonds)
        return;
    const __m128 one = _mm_set1_ps(1.0f), zero = _mm_setzero_ps();
    __m128 inv_r = _mm_div_ps(one, _mm_sqrt_ps(_mm_or_ps(pp_sel(bond, r2),
                                                          _mm_andnot_ps(bond, one))));
    __m128 nx = _mm_mul_ps(dx, inv_r), ny = _mm_mul_ps(dy, inv_r), nz = _mm_mul_ps(dz, inv_r);
    __m128 r = _mm_mul_ps(r2, inv_r);
    __m128 tsum = _mm_add_ps(_mm_set1_ps(a->t), v3);
    __m128 len = _mm_mul_ps(_mm_set1_ps(c->length),
                            _mm_add_ps(one, _mm_mul_ps(_mm_set1_ps(c->expansion), tsum)));
    __m128 len2 = _mm_mul_ps(len, len);
    __m128 far = _mm_cmpgt_ps(r2, _mm_mul_ps(_mm_set1_ps(c->rmin2), len2));
    __m128 q2 = _mm_or_ps(pp_sel(far, _mm_mul_ps(len2, _mm_mul_ps(inv_r, inv_r))),
                          _mm_andnot_ps(far, _mm_set1_ps(c->inv_rmin2)));
    __m128 u = _mm_mul_ps(_mm_sub_ps(r, _mm_set1_ps(c->taper)), _mm_set1_ps(c->inv_taper_span));
    u = _mm_min_ps(_mm_max_ps(u, zero), one);
    __m128 w = _mm_sub_ps(one, _mm_mul_ps(_mm_mul_ps(u, u),
                                          _mm_sub_ps(_mm_set1_ps(3.0f), _mm_add_ps(u, u))));
    __m128 dv = _mm_add_ps(_mm_add_ps(_mm_mul_ps(_mm_sub_ps(v0, _mm_set1_ps(a->vx)), nx),
                                      _mm_mul_ps(_mm_sub_ps(v1, _mm_set1_ps(a->vy)), ny)),
                           _mm_mul_ps(_mm_sub_ps(v2, _mm_set1_ps(a->vz)), nz));
    __m128 law = _mm_sub_ps(q2, _mm_mul_ps(q2, q2));
    __m128 soft = _mm_sub_ps(one, _mm_mul_ps(_mm_set1_ps(c->softening), tsum));
    __m128 pull = _mm_cmpgt_ps(law, zero);
    law = _mm_or_ps(pp_sel(pull, _mm_mul_ps(law, soft)), _mm_andnot_ps(pull, law));
    w = pp_sel(bond, w);
    __m128 f = _mm_mul_ps(_mm_add_ps(_mm_mul_ps(_mm_set1_ps(c->bond), law),
                                     _mm_mul_ps(_mm_set1_ps(c->damping), dv)), w);
    f = pp_sel(bond, f);
    __m128 fx = _mm_mul_ps(f, nx), fy = _mm_mul_ps(f, ny), fz = _mm_mul_ps(f, nz);
    __m128 flow = _mm_mul_ps(_mm_mul_ps(_mm_set1_ps(c->conduction), w),
                             _mm_sub_ps(v3, _mm_set1_ps(a->t)));
    fx = pp_sel(bond, fx);
    fy = pp_sel(bond, fy);
    fz = pp_sel(bond, fz);
    flow = pp_sel(bond, flow);
    sum[0] = _mm_add_ps(sum[0], fx);
    sum[1] = _mm_add_ps(sum[1], fy);
    sum[2] = _mm_add_ps(sum[2], fz);
    sum[3] = _mm_add_ps(sum[3], flow);
    sum[4] = _mm_add_ps(sum[4], w);
    float ox[4], oy[4], oz[4], of[4], ow[4];
    _mm_storeu_ps(ox, fx);
    _mm_storeu_ps(oy, fy);
    _mm_storeu_ps(oz, fz);
    _mm_storeu_ps(of, flow);
    _mm_storeu_ps(ow, w);
    /* Every lane, bonded or not (a lane without a bond adds zeros, which changes nothing,
       and the padding's sentinel has its own record): no branch to mispredict. */
    for (int l = 0; l < 4; l++) {
        lava_pt_acc *o = &c->acc[js[l]];
        o->ax -= ox[l];
        o->ay -= oy[l];
        o->az -= oz[l];
        o->heat -= of[l];
        o->nb += ow[l];
    }
}

/* All of particle a's list entries: blocks of four, the rest one by one. */
LAVA_PT_INLINE void pair_list(lava_sim *s, const pair_ctx *c, pair_i *a, const uint32_t *js,
                              uint32_t count)
{
    __m128 sum[5];
    for (int q = 0; q < 5; q++)
        sum[q] = _mm_setzero_ps();
    uint32_t k = 0;
    for (; k + 4 <= count; k += 4)
        pair_four(s, c, a, sum, js + k);
    float t[5][4];
    for (int q = 0; q < 5; q++)
        _mm_storeu_ps(t[q], sum[q]);
    a->ax += (t[0][0] + t[0][1]) + (t[0][2] + t[0][3]);
    a->ay += (t[1][0] + t[1][1]) + (t[1][2] + t[1][3]);
    a->az += (t[2][0] + t[2][1]) + (t[2][2] + t[2][3]);
    a->heat += (t[3][0] + t[3][1]) + (t[3][2] + t[3][3]);
    a->nb += (t[4][0] + t[4][1]) + (t[4][2] + t[4][3]);
    for (; k < count; k++)
        pair_one(s, c, a, js[k]);
}
#else
LAVA_PT_INLINE void pair_list(lava_sim *s, const pair_ctx *c, pair_i *a, const uint32_t *js,
                              uint32_t count)
{
    for (uint32_t k = 0; k < count; k++)
        pair_one(s, c, a, js[k]);
}
#endif

/* The contiguous neighbour ranges of a cell that make each pair appear once: its +x neighbour
   (if inside the row) and the three-cell rows at (dy, dz) = (1, 0), (-1..1, 1) -- 13 of the 26
   neighbours. Returns how many ranges it wrote into r0/r1 (at most 5). */
static int forward_ranges(const lava_pt_grid *g, int cx, int cy, int cz, uint32_t r0[5],
                          uint32_t r1[5])
{
    static const int rows[4][2] = {{1, 0}, {-1, 1}, {0, 1}, {1, 1}}; /* (dy, dz) */
    const int nxc = g->dim[0], nyc = g->dim[1], nzc = g->dim[2];
    uint32_t cell = (uint32_t)cx + (uint32_t)nxc * ((uint32_t)cy + (uint32_t)nyc * (uint32_t)cz);
    int nr = 0;
    if (cx + 1 < nxc) {
        r0[nr] = g->start[cell + 1];
        r1[nr++] = g->start[cell + 2];
    }
    for (int k = 0; k < 4; k++) {
        int ny = cy + rows[k][0], nz = cz + rows[k][1];
        if (ny < 0 || ny >= nyc || nz >= nzc)
            continue;
        uint32_t row = (uint32_t)nxc * ((uint32_t)ny + (uint32_t)nyc * (uint32_t)nz);
        int lo = cx > 0 ? cx - 1 : 0, hi = cx + 1 < nxc ? cx + 1 : nxc - 1;
        r0[nr] = g->start[row + (uint32_t)lo];
        r1[nr++] = g->start[row + (uint32_t)hi + 1];
    }
    return nr;
}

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

/* Stage 1: the Verlet neighbour list. Rebuilt (cell sort + one cell-list sweep with the range
   widened by a skin) only when some particle has moved more than half the skin since the last
   build: every 3 to 5 substeps in a busy lamp (blobs rising at cm/s move as a whole). */
static void stage_neighbours(lava_sim *s)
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
        uint32_t cell = (uint32_t)cx + (uint32_t)g->dim[0] * ((uint32_t)cy + (uint32_t)g->dim[1] * (uint32_t)cz);
        uint32_t a0 = g->start[cell], a1 = g->start[cell + 1];
        if (a0 == a1)
            continue;
        uint32_t r0[6], r1[6];
        int nr = forward_ranges(g, cx, cy, cz, r0 + 1, r1 + 1) + 1;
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

static void pairs_from_cells(lava_sim *s, const pair_ctx *cp);

/* Stage 2: forces, heat flow and contacts of every pair closer than the interaction range,
   from the neighbour list (or, if it could not be built, straight from the cell list). */
static void stage_pairs(lava_sim *s, double h)
{
    uint32_t n = s->n;
    s->contact_count = 0;
    /* Pack what a pair reads into one 32-byte record per particle, and what it writes into
       another: a neighbour costs one cache line each way instead of eight and five. */
    for (uint32_t i = 0; i < n; i++)
        s->body[i] = (lava_pt_body){s->x[i], s->y[i], s->z[i], s->blob[i],
                                  s->vx[i], s->vy[i], s->vz[i], s->t[i]};
    /* The padding's sentinel: far from everything (its squared distance stays finite in
       float), in no blob, so it never touches or bonds. */
    s->body[n] = (lava_pt_body){1e18f, 1e18f, 1e18f, UINT32_MAX, 0.0f, 0.0f, 0.0f, 0.0f};
    memset(s->acc, 0, n * sizeof *s->acc);

    /* Explicit heat flow stays stable while (rate * neighbours * h) < 1. */
    double conduction = LAVA_PT_CONDUCTION * s->surface_scale * s->surface_scale;
    if (conduction * 2.0 * LAVA_PT_NEIGHBOURS_FULL * h > 0.5)
        conduction = 0.5 / (2.0 * LAVA_PT_NEIGHBOURS_FULL * h);
    const pair_ctx c = {
        .body = s->body, .acc = s->acc,
        .contact2 = (float)(s->contact * s->contact), .cut2 = (float)(s->cutoff * s->cutoff),
        .reach2 = (float)(fmax(s->contact, s->cutoff) * fmax(s->contact, s->cutoff)),
        .taper = (float)s->taper, .inv_taper_span = (float)(1.0 / (s->cutoff - s->taper)),
        .length = (float)s->bond_length,
        .rmin2 = (float)(LAVA_PT_R_MIN * LAVA_PT_R_MIN),
        .inv_rmin2 = (float)(1.0 / (LAVA_PT_R_MIN * LAVA_PT_R_MIN)),
        .tiny = (float)(1e-6 * s->bond_length), .tiny2 = (float)(1e-12 * s->bond_length * s->bond_length),
        .expansion = (float)(LAVA_KIT_EXPANSION / 6.0), /* cube root of 1/(1 - a T), per end */
        .softening = (float)(0.5 * LAVA_PT_BOND_SOFTENING),
        .bond = (float)s->bond_accel, .damping = (float)s->damping,
        .conduction = (float)conduction,
    };
    if (s->nbr_valid) {
        const uint32_t *start = s->nbr_start, *list = s->nbr;
        for (uint32_t i = 0; i < n; i++) {
            pair_i a;
            pair_load(&c, i, &a);
            pair_list(s, &c, &a, list + start[i], start[i + 1] - start[i]);
            pair_store(&c, &a);
        }
    } else {
        pairs_from_cells(s, &c);
    }
}

/* The pair sweep straight from the cell list, for when the neighbour list overflowed. */
static void pairs_from_cells(lava_sim *s, const pair_ctx *cp)
{
    const pair_ctx c = *cp;
    uint32_t n = s->n;
    const lava_pt_grid *g = &s->grid;
    lava_pt_grid_build(&s->grid, s->x, s->y, s->z, n, NULL);
    for (int cz = 0; cz < g->dim[2]; cz++)
    for (int cy = 0; cy < g->dim[1]; cy++)
    for (int cx = 0; cx < g->dim[0]; cx++) {
        uint32_t cell = (uint32_t)cx + (uint32_t)g->dim[0] * ((uint32_t)cy + (uint32_t)g->dim[1] * (uint32_t)cz);
        uint32_t a0 = g->start[cell], a1 = g->start[cell + 1];
        if (a0 == a1)
            continue;
        uint32_t r0[5], r1[5];
        int nr = forward_ranges(g, cx, cy, cz, r0, r1);
        for (uint32_t p = a0; p < a1; p++) {
            pair_i a;
            uint32_t i = g->order[p];
            pair_load(&c, i, &a);
            for (uint32_t q = p + 1; q < a1; q++)
                pair_one(s, &c, &a, g->order[q]);
            for (int k = 0; k < nr; k++)
                for (uint32_t q = r0[k]; q < r1[k]; q++)
                    pair_one(s, &c, &a, g->order[q]);
            pair_store(&c, &a);
        }
    }
}

/* Stage 3: buoyancy (density falls with temperature), the velocity update, drag towards the
   still liquid and the speed cap. The liquid drags on a blob's surface, so a buried particle
   feels only part of it (big blobs move faster than small ones, as in a real lamp); the drag
   is implicit, so any rate and step are stable. */
static void stage_body(lava_sim *s, double h)
{
    const float g = (float)LAVA_KIT_GRAVITY, rho0 = (float)LAVA_KIT_RHO_COLD;
    const float alpha = (float)LAVA_KIT_EXPANSION, hf = (float)h;
    const float melt_lo = (float)(LAVA_KIT_MELT_T - LAVA_KIT_MELT_RANGE);
    const float inv_melt = (float)(1.0 / (2.0 * LAVA_KIT_MELT_RANGE));
    const float drag = (float)(LAVA_PT_DRAG * s->drag_scale), inner = (float)LAVA_PT_DRAG_INTERIOR;
    const float skin = (float)s->surface_scale;
    const float agitation = (float)LAVA_PT_AGITATION;
    const float vmax2 = (float)(LAVA_PT_MAX_SPEED * LAVA_PT_MAX_SPEED);
    for (uint32_t i = 0; i < s->n; i++) {
        /* Wax expands most as it melts: density falls along a smooth step around the
           melting temperature (plus nothing outside it), so wax is clearly heavy or light. */
        float m = (s->t[i] - melt_lo) * inv_melt;
        m = m < 0.0f ? 0.0f : m > 1.0f ? 1.0f : m;
        float rho = rho0 * (1.0f - alpha * m * m * (3.0f - 2.0f * m));
        float buoy = g * (1.0f - rho) / rho;
        const lava_pt_acc *acc = &s->acc[i];
        float c = drag * (inner + (1.0f - inner) * exposure_weight(acc->nb, skin));
        float keep = 1.0f / (1.0f + c * hf);
        /* Molten wax is agitated: a random kick whose spread balances this drag at a thermal
           speed^2 of AGITATION * T per axis (fluctuation-dissipation), so hot wax flows like
           a liquid while cold wax sets; three 21-bit uniforms from one draw. */
        float kick = sqrtf(6.0f * c * agitation * s->t[i] * hf);
        uint64_t r = lava_prng_next(&s->rng);
        float kx = (float)(r & 0x1fffff) * (2.0f / 0x200000) - 1.0f;
        float ky = (float)((r >> 21) & 0x1fffff) * (2.0f / 0x200000) - 1.0f;
        float kz = (float)((r >> 42) & 0x1fffff) * (2.0f / 0x200000) - 1.0f;
        float vx = (s->vx[i] + acc->ax * hf + kick * kx) * keep;
        float vy = (s->vy[i] + (acc->ay + buoy) * hf + kick * ky) * keep;
        float vz = (s->vz[i] + acc->az * hf + kick * kz) * keep;
        float v2 = vx * vx + vy * vy + vz * vz;
        if (v2 > vmax2) {
            float k = sqrtf(vmax2 / v2);
            vx *= k;
            vy *= k;
            vz *= k;
        }
        s->vx[i] = vx;
        s->vy[i] = vy;
        s->vz[i] = vz;
    }
}

/* Stage 4: elastic impulses between touching particles of different blobs. */
static void stage_collide(lava_sim *s)
{
    for (uint32_t k = 0; k < s->contact_count; k++) {
        uint32_t i = s->contacts[2 * k], j = s->contacts[2 * k + 1];
        double d[3] = {(double)s->x[j] - s->x[i], (double)s->y[j] - s->y[i],
                       (double)s->z[j] - s->z[i]};
        double r = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]), n[3];
        if (r > 1e-9 * s->contact) {
            for (int q = 0; q < 3; q++)
                n[q] = d[q] / r;
        } else {
            lava_pt_collide_fallback_normal(i, j, n);
        }
        double v1[3] = {s->vx[i], s->vy[i], s->vz[i]}, v2[3] = {s->vx[j], s->vy[j], s->vz[j]};
        if (lava_pt_collide_impulse(1.0, 1.0, n, v1, v2)) {
            s->vx[i] = (float)v1[0]; s->vy[i] = (float)v1[1]; s->vz[i] = (float)v1[2];
            s->vx[j] = (float)v2[0]; s->vy[j] = (float)v2[1]; s->vz[j] = (float)v2[2];
            lava_pt_note_bounce(s, i, j);
        }
    }
}

/* Stage 5: positions from the new velocities (symplectic Euler). */
static void stage_move(lava_sim *s, double h)
{
    const float hf = (float)h;
    for (uint32_t i = 0; i < s->n; i++) {
        s->x[i] += s->vx[i] * hf;
        s->y[i] += s->vy[i] * hf;
        s->z[i] += s->vz[i] * hf;
    }
}

/* Stage 6: pushes touching particles of different blobs apart so blobs do not interpenetrate. */
static void stage_separate(lava_sim *s)
{
    for (uint32_t k = 0; k < s->contact_count; k++) {
        uint32_t i = s->contacts[2 * k], j = s->contacts[2 * k + 1];
        double p1[3] = {s->x[i], s->y[i], s->z[i]}, p2[3] = {s->x[j], s->y[j], s->z[j]};
        if (lava_pt_collide_separate(1.0, 1.0, s->contact, p1, p2, i, j) > 0.0) {
            s->x[i] = (float)p1[0]; s->y[i] = (float)p1[1]; s->z[i] = (float)p1[2];
            s->x[j] = (float)p2[0]; s->y[j] = (float)p2[1]; s->z[j] = (float)p2[2];
        }
    }
}

int lava_pt_clear_of_glass(const lava_sim *s, uint32_t i)
{
    const lava_bottle *b = &s->lamp.bottle;
    double x = s->x[i], y = s->y[i], z = s->z[i];
    if (!(y >= s->radius && y <= b->height - s->radius) || !isfinite(s->vx[i]) ||
        !isfinite(s->vy[i]) || !isfinite(s->vz[i]))
        return 0;
    int k = (int)(y * s->wall_band_scale);
    k = k < 0 ? 0 : k >= LAVA_PT_WALL_BANDS ? LAVA_PT_WALL_BANDS - 1 : k;
    return x * x + z * z <= s->wall_clear2[k];
}

/* Stage 7: the glass. */
static void stage_walls(lava_sim *s)
{
    for (uint32_t i = 0; i < s->n; i++)
        if (!lava_pt_clear_of_glass(s, i))
            lava_pt_contain(s, i);
}

/* Stage 8: temperature: heat shared with bonded neighbours, the bulb's heating near the bottom
   centre and cooling towards the liquid (both exact for the step), clamped to [0, 1]. */
static void stage_heat(lava_sim *s, double h)
{
    const lava_bottle *b = &s->lamp.bottle;
    /* The bulb's power is shared by the wax it heats (a region that scales with the wax
       volume), so the rate goes as power per wax volume; and the bulb and its base warm up
       from cold before they heat fully. */
    double qmax = LAVA_PT_BULB_RATE * s->param[LAVA_PTP_HEAT] *
                  (s->lamp.bulb_power / s->lamp.wax_volume) / LAVA_PT_BULB_REFERENCE *
                  (1.0 - exp(-s->sim_time / LAVA_KIT_BULB_WARMUP));
    double cool = s->param[LAVA_PTP_COOLING];
    const float inv_s2 = (float)(1.0 / (s->bulb_sigma * s->bulb_sigma));
    const float inv_d2 = (float)(1.0 / (s->bulb_depth * s->bulb_depth));
    const float inv_h = (float)(b->height > 0.0 ? 1.0 / b->height : 0.0);
    const float hf = (float)h, skin = (float)s->surface_scale;
    for (uint32_t i = 0; i < s->n; i++) {
        float T = s->t[i] + s->acc[i].heat * hf;
        float x = s->x[i], y = s->y[i], z = s->z[i];
        float d2 = (x * x + z * z) * inv_s2 + y * y * inv_d2;
        float q = d2 < 16.0f ? (float)qmax * expf(-d2) : 0.0f;
        float ty = s->y[i] * inv_h;
        ty = ty < 0.0f ? 0.0f : ty > 1.0f ? 1.0f : ty;
        float tl = (float)LAVA_PT_LIQUID_T_BOTTOM +
                   (float)(LAVA_PT_LIQUID_T_TOP - LAVA_PT_LIQUID_T_BOTTOM) * ty;
        float c = (float)cool * ((float)LAVA_PT_COOL_INTERIOR +
                                 (float)(1.0 - LAVA_PT_COOL_INTERIOR) *
                                     exposure_weight(s->acc[i].nb, skin));
        float k = q + c;
        if (k > 0.0f) {
            float eq = (q + c * tl) / k, x = k * hf;
            /* exp(-x): at lamp rates x is a few thousandths, where four Taylor terms are
               exact in float (the error, x^5 / 120, is below 3e-9 for x < 0.05). */
            float decay = x < 0.05f ? 1.0f - x * (1.0f - x * (0.5f - x * (1.0f / 6.0f - x *
                                                                (1.0f / 24.0f))))
                                    : expf(-x);
            T = eq + (T - eq) * decay;
        }
        if (!(T > 0.0f))
            T = 0.0f; /* also NaN */
        if (T > 1.0f)
            T = 1.0f;
        s->t[i] = T;
    }
}

void lava_pt_substep(lava_sim *s, double h)
{
    stage_neighbours(s);
    stage_pairs(s, h);
    stage_body(s, h);
    stage_collide(s);
    stage_move(s, h);
    stage_separate(s);
    stage_walls(s);
    stage_heat(s, h);
    s->substeps_done++;
}

void lava_pt_note_bounce(lava_sim *s, uint32_t i, uint32_t j)
{
    uint32_t a = s->blob[i], b = s->blob[j];
    if (a > b) {
        uint32_t t = a;
        a = b;
        b = t;
    }
    uint64_t key = ((uint64_t)(a + 1) << 32) | (uint64_t)(b + 1);
    uint32_t mask = LAVA_PT_CONTACT_SET - 1;
    uint32_t slot = (uint32_t)((key * 0x9e3779b97f4a7c15ull) >> 40) & mask;
    while (s->pair_table[slot]) {
        if (s->pair_table[slot] == key)
            return;
        slot = (slot + 1) & mask;
    }
    if (s->pair_count >= LAVA_PT_CONTACT_SET / 2)
        return; /* full: further pairs this pass go uncounted */
    s->pair_table[slot] = key;
    s->pair_list[s->pair_count++] = slot;
}

void lava_pt_advance(lava_sim *s, double dt)
{
    if (!(dt > 0.0))
        return; /* also NaN */
    if (dt > 1e6)
        dt = 1e6;
    double min_sub = s->param[LAVA_PTP_SUBSTEPS];
    double cap = floor(LAVA_PT_MAX_WORK / (double)s->n);
    if (cap > LAVA_PT_MAX_SUBSTEPS) cap = LAVA_PT_MAX_SUBSTEPS;
    if (cap < 8.0) cap = 8.0;
    if (cap < min_sub) cap = min_sub;
    double need = ceil(dt / s->stable_dt);
    if (need < min_sub)
        need = min_sub;
    double h;
    uint32_t count;
    if (need > cap) {
        count = (uint32_t)cap;
        h = s->stable_dt;
        double lost = dt - h * count;
        s->dropped_time += lost;
        if (!s->warned_dropped) {
            s->warned_dropped = 1;
            fprintf(stderr, "particles: a step of %g s needs %.0f substeps of %g s; taking %u "
                    "and not simulating %g s (said once; see docs/backend-particles.md)\n",
                    dt, need, s->stable_dt, count, lost);
        }
    } else {
        count = (uint32_t)need;
        h = dt / count;
    }
    for (uint32_t k = 0; k < count; k++) {
        lava_pt_substep(s, h);
        s->sim_time += h;
        s->since_pass += h;
        if (s->since_pass >= LAVA_PT_BLOB_INTERVAL) {
            s->since_pass = 0.0;
            lava_pt_blob_pass(s, 1);
        }
    }
}
