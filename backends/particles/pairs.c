/* Particle backend: the pair sweep (bond forces, dashpots, heat flow and contacts of every pair
   closer than the interaction range), from the neighbour list or straight from the cells. */
#include "sim.h"
#include "collide.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

static void pairs_from_cells(lava_sim *s, const pair_ctx *cp);

/* Forces, heat flow and contacts of every pair closer than the interaction range,
   from the neighbour list (or, if it could not be built, straight from the cell list). */
void lava_pt_stage_pairs(lava_sim *s, double h)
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
        uint32_t cell = lava_pt_grid_index(g, cx, cy, cz);
        uint32_t a0 = g->start[cell], a1 = g->start[cell + 1];
        if (a0 == a1)
            continue;
        uint32_t r0[5], r1[5];
        int nr = lava_pt_grid_forward_ranges(g, cx, cy, cz, r0, r1);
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
