/* Particle backend: surface tension's lowest mode. Bonds between nearest neighbours make wax
   an elastic solid that keeps whatever shape a split left it in (a blob pulled out 2:1 is
   still 2:1 twenty simulated seconds later), so nothing rounds a drop. Each substep every free blob is drawn
   towards the drop a liquid would make of it: its moment ellipsoid (the covariance of its
   particles) relaxes towards a spheroid of the same volume, upright, as tall as the blob's
   vertical speed makes a drop (longer rising, flattened falling). The pull on each particle is
   linear in its offset from the blob's centre, so it moves no blob's centre and keeps its
   volume; the bonds, the dashpots and the drag decide how fast the shape follows. */
#include "sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Per blob: the particle count, and sums of position, velocity, the products of position
   (xx, yy, zz, xy, xz, yz), of velocity and position, of the bond force and of force and
   position. */
typedef struct lava_pt_moments {
    double n, x, y, z, vx, vy, vz, xx, yy, zz, xy, xz, yz;
    double v[3][3]; /* sums of v_i x_j */
    double f[3], fx[3][3]; /* sums of the bond force, and of F_i x_j */
} lava_pt_moments;

/* Per blob: the pull's matrix and the centre it acts about. */
typedef struct lava_pt_pull {
    float g[3][3], c[3];
} lava_pt_pull;

int lava_pt_tension_reserve(lava_sim *s, uint32_t blobs)
{
    if (blobs <= s->tension_cap)
        return 0;
    uint32_t cap = s->tension_cap ? s->tension_cap : 64u;
    while (cap < blobs)
        cap *= 2u;
    lava_pt_moments *m = realloc(s->tension_sums, (size_t)cap * sizeof *m);
    if (!m)
        return -1;
    s->tension_sums = m;
    lava_pt_pull *p = realloc(s->tension_pull, (size_t)cap * sizeof *p);
    if (!p)
        return -1;
    s->tension_pull = p;
    s->tension_cap = cap;
    return 0;
}

/* out = S C^-1, with C^-1 as its adjugate over its determinant. */
static void times_inverse(const double S[3][3], const double adj[3][3], double det,
                          double out[3][3])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double sum = 0.0;
            for (int q = 0; q < 3; q++)
                sum += S[i][q] * adj[q][j];
            out[i][j] = sum / det;
        }
}

/* The pull for one blob's moments: G = -k sym((C - D) C^-1), with C the covariance and D the
   drop's (same determinant, upright, aspect from the mean vertical speed). Under velocities
   G (x - c) the covariance moves as dC/dt = -2k (C - D): straight towards the drop. With
   the shape's damping and the bonds' shear taken away (below), all scaled by `ease`. Leaves
   *p zero for a blob the pull leaves alone (too small or too big, just freed, flat). */
static void pull_of(const lava_pt_moments *m, double k, double damping, double particle_volume,
                    double most, double ease, lava_pt_pull *p)
{
    memset(p, 0, sizeof *p);
    if (m->n < LAVA_PT_TENSION_MIN_PARTICLES || m->n * particle_volume < LAVA_PT_TENSION_MIN_VOLUME ||
        m->n > most || !(ease > 0.0))
        return;
    k *= ease;
    damping *= ease;
    double inv = 1.0 / m->n, c[3] = {m->x * inv, m->y * inv, m->z * inv};
    double C[3][3];
    C[0][0] = m->xx * inv - c[0] * c[0];
    C[1][1] = m->yy * inv - c[1] * c[1];
    C[2][2] = m->zz * inv - c[2] * c[2];
    C[0][1] = C[1][0] = m->xy * inv - c[0] * c[1];
    C[0][2] = C[2][0] = m->xz * inv - c[0] * c[2];
    C[1][2] = C[2][1] = m->yz * inv - c[1] * c[2];
    double adj[3][3];
    adj[0][0] = C[1][1] * C[2][2] - C[1][2] * C[2][1];
    adj[0][1] = C[0][2] * C[2][1] - C[0][1] * C[2][2];
    adj[0][2] = C[0][1] * C[1][2] - C[0][2] * C[1][1];
    adj[1][0] = C[1][2] * C[2][0] - C[1][0] * C[2][2];
    adj[1][1] = C[0][0] * C[2][2] - C[0][2] * C[2][0];
    adj[1][2] = C[0][2] * C[1][0] - C[0][0] * C[1][2];
    adj[2][0] = C[1][0] * C[2][1] - C[1][1] * C[2][0];
    adj[2][1] = C[0][1] * C[2][0] - C[0][0] * C[2][1];
    adj[2][2] = C[0][0] * C[1][1] - C[0][1] * C[1][0];
    double det = C[0][0] * adj[0][0] + C[0][1] * adj[1][0] + C[0][2] * adj[2][0];
    double trace = C[0][0] + C[1][1] + C[2][2];
    /* A sheet or a line of particles (or a non-finite one) has no ellipsoid to round. */
    if (!(det > 1e-6 * trace * trace * trace))
        return;
    double aspect = lava_kit_drop_aspect(m->vy * inv);
    double side = cbrt(det / (aspect * aspect)); /* the drop's horizontal variance */
    double D[3] = {side, side * aspect * aspect, side};
    double S[3][3], M[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            S[i][j] = C[i][j] - (i == j ? D[i] : 0.0);
    times_inverse(S, adj, det, M);
    /* A blob far from a drop (thin in some direction) is pulled no harder than one twice
       as long as wide, so a strong pull cannot overshoot and tear it. */
    double norm = 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            norm += M[i][j] * M[i][j];
    double scale = norm > 1.0 ? 1.0 / sqrt(norm) : 1.0;
    /* The shape's rate of change: the velocity gradient's symmetric part, V C^-1 with V the
       covariance of velocity and position, damped (the wax's viscosity on its shape). */
    double mv[3] = {m->vx * inv, m->vy * inv, m->vz * inv}, L[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            S[i][j] = m->v[i][j] * inv - mv[i] * c[j];
    times_inverse(S, adj, det, L);
    /* The bonds' affine part: the least-squares fit A (x - c) of their forces, A = P C^-1
       with P the covariance of force and position. Its symmetric, traceless part is the
       elastic memory of a shape (a liquid holds no shear at rest): taken away, so only the
       pull and the drag shape the blob, while the bonds keep its volume and its grain. */
    double mf[3] = {m->f[0] * inv, m->f[1] * inv, m->f[2] * inv}, A[3][3];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            S[i][j] = m->fx[i][j] * inv - mf[i] * c[j];
    times_inverse(S, adj, det, A);
    double trace_a = (A[0][0] + A[1][1] + A[2][2]) / 3.0;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            p->g[i][j] = (float)(-0.5 * k * scale * (M[i][j] + M[j][i]) -
                                 0.5 * damping * (L[i][j] + L[j][i]) -
                                 ease * (0.5 * (A[i][j] + A[j][i]) - (i == j ? trace_a : 0.0)));
        p->c[i] = (float)c[i];
    }
}

void lava_pt_stage_tension(lava_sim *s)
{
    double k = s->param[LAVA_PTP_SURFACE_TENSION];
    double damping = LAVA_PT_TENSION_DAMPING * 2.0 * sqrt(k > 0.0 ? k : 0.0);
    double volume = s->spacing * s->spacing * s->spacing; /* wax per particle */
    double most = LAVA_PT_TENSION_MAX_SHARE * s->n;
    uint32_t blobs = s->blob_count;
    if (!(k > 0.0) || blobs == 0 || lava_pt_tension_reserve(s, blobs) != 0)
        return;
    lava_pt_moments *sum = s->tension_sums;
    lava_pt_pull *pull = s->tension_pull;
    memset(sum, 0, blobs * sizeof *sum);
    for (uint32_t i = 0; i < s->n; i++) {
        uint32_t b = s->blob[i];
        if (b >= blobs || s->blob_grounded[b])
            continue;
        double x = s->x[i], y = s->y[i], z = s->z[i];
        lava_pt_moments *m = &sum[b];
        m->n += 1.0;
        m->x += x;
        m->y += y;
        m->z += z;
        double v[3] = {s->vx[i], s->vy[i], s->vz[i]}, r[3] = {x, y, z};
        m->vx += v[0];
        m->vy += v[1];
        m->vz += v[2];
        const lava_pt_acc *ac = &s->acc[i];
        double f[3] = {ac->ax, ac->ay, ac->az};
        for (int a = 0; a < 3; a++) {
            m->f[a] += f[a];
            for (int q = 0; q < 3; q++) {
                m->v[a][q] += v[a] * r[q];
                m->fx[a][q] += f[a] * r[q];
            }
        }
        m->xx += x * x;
        m->yy += y * y;
        m->zz += z * z;
        m->xy += x * y;
        m->xz += x * z;
        m->yz += y * z;
    }
    for (uint32_t b = 0; b < blobs; b++)
        pull_of(&sum[b], k, damping, volume, most,
                fmin(1.0, s->blob_age[b] / LAVA_PT_TENSION_EASE), &pull[b]);
    for (uint32_t i = 0; i < s->n; i++) {
        uint32_t b = s->blob[i];
        if (b >= blobs || s->blob_grounded[b])
            continue;
        const lava_pt_pull *p = &pull[b];
        float d[3] = {s->x[i] - p->c[0], s->y[i] - p->c[1], s->z[i] - p->c[2]};
        lava_pt_acc *a = &s->acc[i];
        a->ax += p->g[0][0] * d[0] + p->g[0][1] * d[1] + p->g[0][2] * d[2];
        a->ay += p->g[1][0] * d[0] + p->g[1][1] * d[1] + p->g[1][2] * d[2];
        a->az += p->g[2][0] * d[0] + p->g[2][1] * d[1] + p->g[2][2] * d[2];
    }
}
