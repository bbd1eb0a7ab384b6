/* Particle backend physics: derived lengths and rates, the glass, and the substep stages past
   the pair sweep (buoyancy and drag, collisions, motion, separation, walls, heat). */
#include "sim.h"
#include "collide.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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


/* ---- Substep stages (step.c runs them in order) -------------------------------------------- */

/* buoyancy (density falls with temperature), the velocity update, drag towards the
   still liquid and the speed cap. The liquid drags on a blob's surface, so a buried particle
   feels only part of it (big blobs move faster than small ones, as in a real lamp); the drag
   is implicit, so any rate and step are stable. */
void lava_pt_stage_body(lava_sim *s, double h)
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

/* elastic impulses between touching particles of different blobs. */
void lava_pt_stage_collide(lava_sim *s)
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

/* positions from the new velocities (symplectic Euler). */
void lava_pt_stage_move(lava_sim *s, double h)
{
    const float hf = (float)h;
    for (uint32_t i = 0; i < s->n; i++) {
        s->x[i] += s->vx[i] * hf;
        s->y[i] += s->vy[i] * hf;
        s->z[i] += s->vz[i] * hf;
    }
}

/* pushes touching particles of different blobs apart so blobs do not interpenetrate. */
void lava_pt_stage_separate(lava_sim *s)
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

/* the glass. */
void lava_pt_stage_walls(lava_sim *s)
{
    for (uint32_t i = 0; i < s->n; i++)
        if (!lava_pt_clear_of_glass(s, i))
            lava_pt_contain(s, i);
}

/* temperature: heat shared with bonded neighbours, the bulb's heating near the bottom
   centre and cooling towards the liquid (both exact for the step), clamped to [0, 1]. */
void lava_pt_stage_heat(lava_sim *s, double h)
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
    const float room = (float)lava_kit_room_shift(&s->lamp); /* a warmer room, a warmer liquid */
    for (uint32_t i = 0; i < s->n; i++) {
        float T = s->t[i] + s->acc[i].heat * hf;
        float x = s->x[i], y = s->y[i], z = s->z[i];
        float d2 = (x * x + z * z) * inv_s2 + y * y * inv_d2;
        float q = d2 < 16.0f ? (float)qmax * expf(-d2) : 0.0f;
        float ty = s->y[i] * inv_h;
        ty = ty < 0.0f ? 0.0f : ty > 1.0f ? 1.0f : ty;
        float tl = room + (float)LAVA_PT_LIQUID_T_BOTTOM +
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
