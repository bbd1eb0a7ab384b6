/* Mesh backend: one blob's substep: its best-fit rotation, the report's two edge springs,
   pressure, the shape limiter, buoyancy and drag, and the symplectic step (SSE2 where there). */
#include "sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

/* Rotation matrix (row-major) of a unit quaternion (w, x, y, z). */
static void blob_quat_matrix(const double q[4], double m[9])
{
    double w = q[0], x = q[1], y = q[2], z = q[3];
    m[0] = 1 - 2 * (y * y + z * z); m[1] = 2 * (x * y - w * z);     m[2] = 2 * (x * z + w * y);
    m[3] = 2 * (x * y + w * z);     m[4] = 1 - 2 * (x * x + z * z); m[5] = 2 * (y * z - w * x);
    m[6] = 2 * (x * z - w * y);     m[7] = 2 * (y * z + w * x);     m[8] = 1 - 2 * (x * x + y * y);
}

/* Rotational part of A (row-major, A = sum x_i q_i^T), warm-started from q: Mueller et al.,
   "A Robust Method to Extract the Rotational Part of Deformations" (2016). Never fails, also
   for flat or inverted A. */
static void blob_fit_rotation(double q[4], const double A[9], int iterations)
{
    for (int it = 0; it < iterations; it++) {
        double R[9];
        blob_quat_matrix(q, R);
        double om[3] = {0, 0, 0}, dot = 0.0;
        for (int c = 0; c < 3; c++) {
            double r[3] = {R[c], R[3 + c], R[6 + c]}, a[3] = {A[c], A[3 + c], A[6 + c]};
            om[0] += r[1] * a[2] - r[2] * a[1];
            om[1] += r[2] * a[0] - r[0] * a[2];
            om[2] += r[0] * a[1] - r[1] * a[0];
            dot += r[0] * a[0] + r[1] * a[1] + r[2] * a[2];
        }
        double inv = 1.0 / (fabs(dot) + 1e-12);
        om[0] *= inv; om[1] *= inv; om[2] *= inv;
        double w = sqrt(om[0] * om[0] + om[1] * om[1] + om[2] * om[2]);
        if (!(w > 1e-9))
            break;
        double sh = sin(0.5 * w) / w, ch = cos(0.5 * w);
        double d[4] = {ch, om[0] * sh, om[1] * sh, om[2] * sh};
        double r[4] = {d[0] * q[0] - d[1] * q[1] - d[2] * q[2] - d[3] * q[3],
                       d[0] * q[1] + d[1] * q[0] + d[2] * q[3] - d[3] * q[2],
                       d[0] * q[2] - d[1] * q[3] + d[2] * q[0] + d[3] * q[1],
                       d[0] * q[3] + d[1] * q[2] - d[2] * q[1] + d[3] * q[0]};
        double l = sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]);
        for (int k = 0; k < 4; k++)
            q[k] = r[k] / l;
    }
    if (!isfinite(q[0]) || !isfinite(q[1]) || !isfinite(q[2]) || !isfinite(q[3])) {
        q[0] = 1.0;
        q[1] = q[2] = q[3] = 0.0;
    }
}

#ifdef __SSE2__
/* (x[0], y[0]) for two pointers: one vector from the first of each, etc. */
static inline __m128d blob_pair(const double *x, const double *y)
{
    return _mm_loadh_pd(_mm_load_sd(x), y);
}
#endif

/* Every face's summed-normal term (b - a) x (c - a) into n4 (3 per face) and the
   volume's 6 V. Two faces per instruction where SSE2 is there, with the same operations in
   the same order as the scalar path (no fused multiply-add), so both give the same bits; the
   volume is summed face by face in order either way. */
static double blob_face_normals(const lava_mh_template *t, const double *restrict p,
                                const double c[3], double *restrict n4)
{
    const uint32_t nf = t->face_count, *fc = t->faces;
    double vol6 = 0.0;
    uint32_t f = 0;
#ifdef __SSE2__
    const __m128d cx = _mm_set1_pd(c[0]), cy = _mm_set1_pd(c[1]), cz = _mm_set1_pd(c[2]);
    for (; f + 2 <= nf; f += 2) {
        const double *a0 = p + 3 * fc[3 * f], *b0 = p + 3 * fc[3 * f + 1];
        const double *c0 = p + 3 * fc[3 * f + 2], *a1 = p + 3 * fc[3 * f + 3];
        const double *b1 = p + 3 * fc[3 * f + 4], *c1 = p + 3 * fc[3 * f + 5];
        __m128d pax = blob_pair(a0, a1), pay = blob_pair(a0 + 1, a1 + 1);
        __m128d paz = blob_pair(a0 + 2, a1 + 2);
        __m128d ax = _mm_sub_pd(pax, cx), ay = _mm_sub_pd(pay, cy), az = _mm_sub_pd(paz, cz);
        __m128d ux = _mm_sub_pd(blob_pair(b0, b1), pax);
        __m128d uy = _mm_sub_pd(blob_pair(b0 + 1, b1 + 1), pay);
        __m128d uz = _mm_sub_pd(blob_pair(b0 + 2, b1 + 2), paz);
        __m128d wx = _mm_sub_pd(blob_pair(c0, c1), pax);
        __m128d wy = _mm_sub_pd(blob_pair(c0 + 1, c1 + 1), pay);
        __m128d wz = _mm_sub_pd(blob_pair(c0 + 2, c1 + 2), paz);
        __m128d nx = _mm_sub_pd(_mm_mul_pd(uy, wz), _mm_mul_pd(uz, wy));
        __m128d ny = _mm_sub_pd(_mm_mul_pd(uz, wx), _mm_mul_pd(ux, wz));
        __m128d nz = _mm_sub_pd(_mm_mul_pd(ux, wy), _mm_mul_pd(uy, wx));
        __m128d d = _mm_add_pd(_mm_add_pd(_mm_mul_pd(ax, nx), _mm_mul_pd(ay, ny)),
                               _mm_mul_pd(az, nz));
        vol6 += _mm_cvtsd_f64(d);
        vol6 += _mm_cvtsd_f64(_mm_unpackhi_pd(d, d));
        double *o = n4 + 3 * (size_t)f;
        _mm_storeu_pd(o, _mm_unpacklo_pd(nx, ny));
        _mm_store_sd(o + 2, nz);
        _mm_storeu_pd(o + 3, _mm_unpackhi_pd(nx, ny));
        _mm_storeh_pd(o + 5, nz);
    }
#endif
    for (; f < nf; f++) {
        const double *pa = p + 3 * fc[3 * f], *pb = p + 3 * fc[3 * f + 1];
        const double *pc = p + 3 * fc[3 * f + 2];
        double ax = pa[0] - c[0], ay = pa[1] - c[1], az = pa[2] - c[2];
        double ux = pb[0] - pa[0], uy = pb[1] - pa[1], uz = pb[2] - pa[2];
        double wx = pc[0] - pa[0], wy = pc[1] - pa[1], wz = pc[2] - pa[2];
        double nx = uy * wz - uz * wy, ny = uz * wx - ux * wz, nz = ux * wy - uy * wx;
        vol6 += ax * nx + ay * ny + az * nz;
        double *o = n4 + 3 * (size_t)f;
        o[0] = nx;
        o[1] = ny;
        o[2] = nz;
    }
    return vol6;
}

/* Both springs of edges k0 .. ne - 1 into f4 (4 per edge from k0: x, y, z, 0): the force on
   its b (its a gets minus that). M is r times the best-fit rotation. SSE2 as for the faces:
   the same bits as the scalar path. */
static void blob_edge_forces(const lava_mh_template *t, const double *restrict p,
                             const double M[9], double r, double ke, double kd, uint32_t k0,
                             uint32_t ne, double *restrict f4)
{
    const uint32_t *e = t->edges;
    const double *qx = t->edge_rest_soa, *qy = qx + t->edge_count, *qz = qy + t->edge_count;
    const double *l0 = t->edge_len;
    uint32_t k = k0;
#ifdef __SSE2__
    const __m128d mke = _mm_set1_pd(-ke), vkd = _mm_set1_pd(kd), vr = _mm_set1_pd(r);
    const __m128d tiny = _mm_set1_pd(1e-12), zero = _mm_setzero_pd();
    const __m128d m0 = _mm_set1_pd(M[0]), m1 = _mm_set1_pd(M[1]), m2 = _mm_set1_pd(M[2]);
    const __m128d m3 = _mm_set1_pd(M[3]), m4 = _mm_set1_pd(M[4]), m5 = _mm_set1_pd(M[5]);
    const __m128d m6 = _mm_set1_pd(M[6]), m7 = _mm_set1_pd(M[7]), m8 = _mm_set1_pd(M[8]);
    for (; k + 2 <= ne; k += 2) {
        const double *i0 = p + 3 * e[2 * k], *j0 = p + 3 * e[2 * k + 1];
        const double *i1 = p + 3 * e[2 * k + 2], *j1 = p + 3 * e[2 * k + 3];
        __m128d dx = _mm_sub_pd(blob_pair(j0, j1), blob_pair(i0, i1));
        __m128d dy = _mm_sub_pd(blob_pair(j0 + 1, j1 + 1), blob_pair(i0 + 1, i1 + 1));
        __m128d dz = _mm_sub_pd(blob_pair(j0 + 2, j1 + 2), blob_pair(i0 + 2, i1 + 2));
        __m128d len = _mm_sqrt_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(dx, dx), _mm_mul_pd(dy, dy)),
                                             _mm_mul_pd(dz, dz)));
        __m128d stretch = _mm_sub_pd(len, _mm_mul_pd(vr, _mm_loadu_pd(l0 + k)));
        /* A zero-length edge divides by zero in its lane; the mask drops that lane. */
        __m128d fl = _mm_and_pd(_mm_cmpgt_pd(len, tiny),
                                _mm_div_pd(_mm_mul_pd(mke, stretch), len));
        __m128d q0 = _mm_loadu_pd(qx + k), q1 = _mm_loadu_pd(qy + k), q2 = _mm_loadu_pd(qz + k);
        __m128d tx = _mm_add_pd(_mm_add_pd(_mm_mul_pd(m0, q0), _mm_mul_pd(m1, q1)),
                                _mm_mul_pd(m2, q2));
        __m128d ty = _mm_add_pd(_mm_add_pd(_mm_mul_pd(m3, q0), _mm_mul_pd(m4, q1)),
                                _mm_mul_pd(m5, q2));
        __m128d tz = _mm_add_pd(_mm_add_pd(_mm_mul_pd(m6, q0), _mm_mul_pd(m7, q1)),
                                _mm_mul_pd(m8, q2));
        __m128d fx = _mm_add_pd(_mm_mul_pd(fl, dx), _mm_mul_pd(vkd, _mm_sub_pd(tx, dx)));
        __m128d fy = _mm_add_pd(_mm_mul_pd(fl, dy), _mm_mul_pd(vkd, _mm_sub_pd(ty, dy)));
        __m128d fz = _mm_add_pd(_mm_mul_pd(fl, dz), _mm_mul_pd(vkd, _mm_sub_pd(tz, dz)));
        double *o = f4 + 4 * (size_t)(k - k0);
        _mm_storeu_pd(o, _mm_unpacklo_pd(fx, fy));
        _mm_storeu_pd(o + 2, _mm_unpacklo_pd(fz, zero));
        _mm_storeu_pd(o + 4, _mm_unpackhi_pd(fx, fy));
        _mm_storeu_pd(o + 6, _mm_unpackhi_pd(fz, zero));
    }
#endif
    for (; k < ne; k++) {
        const double *xi = p + 3 * e[2 * k], *xj = p + 3 * e[2 * k + 1];
        double dx = xj[0] - xi[0], dy = xj[1] - xi[1], dz = xj[2] - xi[2];
        double len = sqrt(dx * dx + dy * dy + dz * dz);
        double fl = len > 1e-12 ? -ke * (len - r * l0[k]) / len : 0.0;
        double tx = M[0] * qx[k] + M[1] * qy[k] + M[2] * qz[k];
        double ty = M[3] * qx[k] + M[4] * qy[k] + M[5] * qz[k];
        double tz = M[6] * qx[k] + M[7] * qy[k] + M[8] * qz[k];
        double *o = f4 + 4 * (size_t)(k - k0);
        o[0] = fl * dx + kd * (tx - dx);
        o[1] = fl * dy + kd * (ty - dy);
        o[2] = fl * dz + kd * (tz - dz);
        o[3] = 0.0;
    }
}

/* out = 0 + row[id[0]] + ... + row[id[5]], added in that order (rows of 3). A padding
   slot's row is zero. */
static inline void blob_gather(const double *restrict rows, const uint32_t *id, double out[3])
{
#ifdef __SSE2__
    __m128d xy = _mm_setzero_pd(), zw = _mm_setzero_pd();
    for (int m = 0; m < LAVA_MH_RING; m++) {
        const double *r = rows + 3 * (size_t)id[m];
        xy = _mm_add_pd(xy, _mm_loadu_pd(r));
        zw = _mm_add_sd(zw, _mm_load_sd(r + 2));
    }
    _mm_storel_pd(out, xy);
    _mm_storeh_pd(out + 1, xy);
    _mm_storel_pd(out + 2, zw);
#else
    double x = 0.0, y = 0.0, z = 0.0;
    for (int m = 0; m < LAVA_MH_RING; m++) {
        const double *r = rows + 3 * (size_t)id[m];
        x += r[0];
        y += r[1];
        z += r[2];
    }
    out[0] = x;
    out[1] = y;
    out[2] = z;
#endif
}

/* Centre, mean velocity and the shape-matching matrix A = sum x_i q_i^T in one pass (SSE2:
   the same sums element by element, so the same bits as the scalar loop). */
static void blob_moments(const lava_mh_template *t, const double *restrict p,
                         const double *restrict v, double c[3], double vm[3], double A[9])
{
    const uint32_t n = t->vertex_count;
    const double *rest = t->rest;
#ifdef __SSE2__
    __m128d cxy = _mm_setzero_pd(), cz = cxy, vxy = cxy, vz = cxy;
    __m128d a0 = cxy, a1 = cxy, a2 = cxy, a67 = cxy, a8 = cxy; /* aj: (A[j], A[3 + j]) */
    for (uint32_t i = 0; i < n; i++) {
        const double *x = p + 3 * i, *q = rest + 3 * i, *w = v + 3 * i;
        __m128d X = _mm_loadu_pd(x), Xz = _mm_load_sd(x + 2);
        __m128d q01 = _mm_loadu_pd(q), q2 = _mm_load_sd(q + 2);
        cxy = _mm_add_pd(cxy, X);
        cz = _mm_add_sd(cz, Xz);
        vxy = _mm_add_pd(vxy, _mm_loadu_pd(w));
        vz = _mm_add_sd(vz, _mm_load_sd(w + 2));
        a0 = _mm_add_pd(a0, _mm_mul_pd(X, _mm_unpacklo_pd(q01, q01)));
        a1 = _mm_add_pd(a1, _mm_mul_pd(X, _mm_unpackhi_pd(q01, q01)));
        a2 = _mm_add_pd(a2, _mm_mul_pd(X, _mm_unpacklo_pd(q2, q2)));
        a67 = _mm_add_pd(a67, _mm_mul_pd(_mm_unpacklo_pd(Xz, Xz), q01));
        a8 = _mm_add_sd(a8, _mm_mul_sd(Xz, q2));
    }
    _mm_storeu_pd(c, cxy);
    _mm_store_sd(c + 2, cz);
    _mm_storeu_pd(vm, vxy);
    _mm_store_sd(vm + 2, vz);
    double t0[2], t1[2], t2[2];
    _mm_storeu_pd(t0, a0);
    _mm_storeu_pd(t1, a1);
    _mm_storeu_pd(t2, a2);
    A[0] = t0[0]; A[1] = t1[0]; A[2] = t2[0];
    A[3] = t0[1]; A[4] = t1[1]; A[5] = t2[1];
    _mm_storeu_pd(A + 6, a67);
    _mm_store_sd(A + 8, a8);
#else
    for (int k = 0; k < 3; k++)
        c[k] = vm[k] = 0.0;
    for (int k = 0; k < 9; k++)
        A[k] = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        const double *x = p + 3 * i, *q = rest + 3 * i;
        for (int k = 0; k < 3; k++) {
            c[k] += x[k];
            vm[k] += v[3 * i + k];
            A[3 * k] += x[k] * q[0];
            A[3 * k + 1] += x[k] * q[1];
            A[3 * k + 2] += x[k] * q[2];
        }
    }
#endif
}

/* The blob's fit for this substep: centre c and mean velocity vm (kept in b too), the best-fit
   rotation from rest (b->q) and M, that rotation scaled by the rest radius *r. */
static void blob_fit(lava_sim *s, lava_mh_blob *b, double c[3], double vm[3], double M[9],
                     double *r)
{
    const lava_mh_template *t = &s->tpl;
    const uint32_t n = t->vertex_count;
    double A[9];
    blob_moments(t, b->p, b->v, c, vm, A);
    for (int k = 0; k < 3; k++) {
        c[k] /= n;
        vm[k] /= n;
    }
    for (int k = 0; k < 3; k++)
        for (int j = 0; j < 3; j++)
            A[3 * k + j] -= n * c[k] * t->rest_mean[j];
    memcpy(b->centre, c, 3 * sizeof *c);
    memcpy(b->vmean, vm, 3 * sizeof *vm);
    blob_fit_rotation(b->q, A, 4);
    *r = lava_mh_blob_radius(s, b);
    blob_quat_matrix(b->q, M);
    for (int k = 0; k < 9; k++)
        M[k] *= *r;
}

/* Volume and its gradient: dV/dx_i = 1/6 sum over i's faces of (b - a) x (c - a) (the origin
   terms cancel around a closed ring), one cross product per face, kept per face in n4 and then
   summed per vertex (t->vface) in the order the faces come. Sets b->volume, puts the volume
   back beyond VOLUME_SLACK (gathering g first: *gathered = 1) and returns the pressure
   coefficient on g. */
static double blob_pressure(lava_sim *s, lava_mh_blob *b, const double c[3], double r,
                            double *restrict n4, int *gathered)
{
    const lava_mh_template *t = &s->tpl;
    const uint32_t n = t->vertex_count;
    double *restrict p = b->p;
    double *restrict g = b->g;
    double vol6 = blob_face_normals(t, p, c, n4);
    b->volume = vol6 / 6.0;
    double v0 = b->volume_full * b->fill;
    /* Pressure: a potential 1/2 kp (V - V0)^2 scaled so a volume strain e pushes each vertex
       out by kp * e * r (cm/s^2); saturates so a badly crushed blob is not flung apart. */
    double strain = v0 > 0.0 ? (v0 - b->volume) / v0 : 0.0;
    /* Beyond VOLUME_SLACK the volume is put back at once: every vertex moves along its
       volume gradient by the least that restores it (to first order), so no load, wall or
       contact can squeeze a blob smaller or blow it up, whatever the pressure setting. */
    double excess = strain > LAVA_MH_VOLUME_SLACK    ? strain - LAVA_MH_VOLUME_SLACK
                  : strain < -LAVA_MH_VOLUME_SLACK ? strain + LAVA_MH_VOLUME_SLACK
                                                     : 0.0;
    /* The gradient is gathered here only when that projection needs it first; otherwise
       in the vertex loop (one pass less over the vertices). */
    *gathered = excess != 0.0;
    if (*gathered) {
        for (uint32_t i = 0; i < n; i++)
            blob_gather(n4, t->vface + LAVA_MH_RING * i, g + 3 * i);
        double g2 = 0.0;
        for (uint32_t i = 0; i < 3 * n; i++)
            g2 += g[i] * g[i];
        if (excess > LAVA_MH_VOLUME_STEP) excess = LAVA_MH_VOLUME_STEP;
        if (excess < -LAVA_MH_VOLUME_STEP) excess = -LAVA_MH_VOLUME_STEP;
        double lam = g2 > 0.0 ? 6.0 * excess * v0 / g2 : 0.0; /* g is 6 dV/dx */
        for (uint32_t i = 0; i < 3 * n; i++)
            p[i] += lam * g[i];
        b->volume += excess * v0;
        strain -= excess;
    }
    if (strain > LAVA_MH_VOLUME_CLAMP) strain = LAVA_MH_VOLUME_CLAMP;
    if (strain < -LAVA_MH_VOLUME_CLAMP) strain = -LAVA_MH_VOLUME_CLAMP;
    const double share = s->clamp_share;
    return v0 > 0.0 ? share * s->k_pressure * strain * n * r * r / (3.0 * v0) / 6.0 : 0.0;
}

/* What every vertex of one kick reads (blob_forces fills it once per substep). */
typedef struct blob_kick {
    const lava_mh_template *t;
    double *p, *g, *v;       /* the blob's positions, gradient (6 dV/dx) and velocities */
    const double *n4;        /* per face volume gradient */
    double *acc, *f4;        /* spring sums ahead (4 per vertex), an edge block's forces */
    const double *buoy;
    double c[3], vm[3], M[9], tether[3];
    double h, r, pc, ke, kd, form, lim, lim2, kshape, stretch;
    int gathered;            /* g gathered already (blob_pressure) */
} blob_kick;

/* The per-substep constants of the kick: the report's two springs per edge (lengthwise, and
   towards the rest vector turned with the blob's best-fit rotation, so a spinning blob is not
   forced back), and the body forces: buoyancy, the leading face's extra drag, the anchor of a
   growing or melting blob (its pull; drag and damping come in integrate). */
static void blob_kick_setup(const lava_sim *s, const lava_mh_blob *b, blob_kick *k)
{
    const double share = s->clamp_share;
    k->ke = s->k_edge * share;
    k->kd = s->k_dir * share;
    const double *vm = k->vm;
    double speed = sqrt(vm[0] * vm[0] + vm[1] * vm[1] + vm[2] * vm[2]);
    /* Form drag only for a moving blob; 0 otherwise (no branch per vertex: which vertices
       lead changes from vertex to vertex, a branch the processor cannot predict). */
    k->form = speed > 1e-6 ? LAVA_MH_FORM_DRAG : 0.0;
    /* The liquid shapes a free blob by its speed: rising it is drawn out upwards, falling
       pressed flat (the report's "Blobs": a force along y in proportion to the height from
       the centre, none on the whole). */
    k->stretch = b->state != LAVA_MH_FREE ? 0.0
                 : vm[1] > 0.0           ? LAVA_MH_SHAPE_RISE * vm[1]
                                         : LAVA_MH_SHAPE_FALL * vm[1];
    for (int q = 0; q < 3; q++)
        k->tether[q] = b->push[q];
    if (b->state != LAVA_MH_FREE)
        for (int q = 0; q < 3; q++)
            k->tether[q] += share * LAVA_MH_TETHER * (b->anchor[q] - k->c[q]);
    k->lim = LAVA_MH_SHAPE_LIMIT * k->r;
    k->lim2 = k->lim * k->lim;
    k->kshape = share * LAVA_MH_SHAPE_STIFFNESS;
}

#define LAVA_MH_INLINE static inline __attribute__((always_inline))

#ifdef __SSE2__
/* The kick's constants in SSE2 lanes: (x, y) pairs and z alone. */
typedef struct blob_kick_sse {
    __m128d cxy, cz, m03, m14, m25, m6, m7, m8, vpc, vh, txy, tz, vmxy, vmz;
} blob_kick_sse;

LAVA_MH_INLINE blob_kick_sse blob_kick_lanes(const blob_kick *k)
{
    const double *M = k->M;
    blob_kick_sse w;
    w.cxy = _mm_loadu_pd(k->c);
    w.cz = _mm_load_sd(k->c + 2);
    w.m03 = _mm_set_pd(M[3], M[0]);
    w.m14 = _mm_set_pd(M[4], M[1]);
    w.m25 = _mm_set_pd(M[5], M[2]);
    w.m6 = _mm_set_sd(M[6]);
    w.m7 = _mm_set_sd(M[7]);
    w.m8 = _mm_set_sd(M[8]);
    w.vpc = _mm_set1_pd(k->pc);
    w.vh = _mm_set1_pd(k->h);
    w.txy = _mm_loadu_pd(k->tether);
    w.tz = _mm_load_sd(k->tether + 2);
    w.vmxy = _mm_loadu_pd(k->vm);
    w.vmz = _mm_load_sd(k->vm + 2);
    return w;
}

/* Vertex i's kick in two lanes (x, y) and z: each component gets the scalar path's operations
   (blob_kick_vertex, with the why of each term) in its order, so the same bits. f4 holds the
   forces of the edge block from edge f4k0; the new velocity is added to (kxy, kz). Returns
   |g_i|^2. */
LAVA_MH_INLINE double blob_kick_vertex_sse(const blob_kick *k, const blob_kick_sse *w,
                                           uint32_t i, uint32_t f4k0, __m128d *kxy, __m128d *kz)
{
    const lava_mh_template *t = k->t;
    const uint32_t *es = t->edge_start, *eb = t->edges + 1;
    double *restrict acc = k->acc;
    const double *restrict f4 = k->f4;
    double *gi = k->g + 3 * i;
    const double *xi = k->p + 3 * i;
    double *ai = acc + 4 * (size_t)i;
    __m128d sxy = _mm_loadu_pd(ai), sz = _mm_load_sd(ai + 2);
    _mm_storeu_pd(ai, _mm_setzero_pd());
    _mm_storeu_pd(ai + 2, _mm_setzero_pd());
    for (uint32_t e = es[i]; e < es[i + 1]; e++) {
        const double *fk = f4 + 4 * (size_t)(e - f4k0);
        double *aj = acc + 4 * (size_t)eb[2 * e];
        __m128d fxy = _mm_loadu_pd(fk), fzw = _mm_loadu_pd(fk + 2);
        sxy = _mm_sub_pd(sxy, fxy);
        sz = _mm_sub_sd(sz, fzw);
        _mm_storeu_pd(aj, _mm_add_pd(_mm_loadu_pd(aj), fxy));
        _mm_storeu_pd(aj + 2, _mm_add_pd(_mm_loadu_pd(aj + 2), fzw));
    }
    const double *q = t->rest + 3 * i;
    const __m128d q0 = _mm_set1_pd(q[0]), q1 = _mm_set1_pd(q[1]), q2 = _mm_set1_pd(q[2]);
    __m128d dxy = _mm_sub_pd(_mm_add_pd(_mm_add_pd(_mm_add_pd(w->cxy, _mm_mul_pd(w->m03, q0)),
                                                   _mm_mul_pd(w->m14, q1)),
                                        _mm_mul_pd(w->m25, q2)),
                             _mm_loadu_pd(xi));
    __m128d dz = _mm_sub_sd(_mm_add_sd(_mm_add_sd(_mm_add_sd(w->cz, _mm_mul_sd(w->m6, q0)),
                                                  _mm_mul_sd(w->m7, q1)),
                                       _mm_mul_sd(w->m8, q2)),
                            _mm_load_sd(xi + 2));
    __m128d dsq = _mm_mul_pd(dxy, dxy);
    double d2 = _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(dsq, _mm_unpackhi_pd(dsq, dsq)),
                                         _mm_mul_sd(dz, dz)));
    if (d2 > k->lim2) {
        double d = sqrt(d2);
        __m128d f = _mm_set1_pd(k->kshape * (d - k->lim) / d);
        sxy = _mm_add_pd(sxy, _mm_mul_pd(f, dxy));
        sz = _mm_add_sd(sz, _mm_mul_sd(f, dz));
    }
    __m128d gxy, gz;
    if (!k->gathered) {
        /* The faces' normals summed in vface order (blob_gather's sums). */
        const uint32_t *id = t->vface + LAVA_MH_RING * i;
        __m128d zw = _mm_setzero_pd();
        gxy = zw;
        for (int m = 0; m < LAVA_MH_RING; m++) {
            const double *rw = k->n4 + 3 * (size_t)id[m];
            gxy = _mm_add_pd(gxy, _mm_loadu_pd(rw));
            zw = _mm_add_sd(zw, _mm_load_sd(rw + 2));
        }
        gz = zw;
        _mm_storeu_pd(gi, gxy);
        _mm_store_sd(gi + 2, gz);
    } else {
        gxy = _mm_loadu_pd(gi);
        gz = _mm_load_sd(gi + 2);
    }
    /* x lane + -0 (the identity, also for -0) where y gets the buoyancy and the stretch. */
    sxy = _mm_add_pd(sxy, _mm_add_pd(_mm_add_pd(_mm_mul_pd(w->vpc, gxy), w->txy),
                                     _mm_set_pd(k->buoy[i] + k->stretch * (xi[1] - k->c[1]),
                                                -0.0)));
    sz = _mm_add_sd(sz, _mm_add_sd(_mm_mul_sd(w->vpc, gz), w->tz));
    __m128d gsq = _mm_mul_pd(gxy, gxy), gvm = _mm_mul_pd(gxy, w->vmxy);
    double g2 = _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(gsq, _mm_unpackhi_pd(gsq, gsq)),
                                         _mm_mul_sd(gz, gz)));
    double gv = _mm_cvtsd_f64(_mm_add_sd(_mm_add_sd(gvm, _mm_unpackhi_pd(gvm, gvm)),
                                         _mm_mul_sd(gz, w->vmz)));
    __m128d f = _mm_set1_pd(k->form * (gv > 0.0 ? gv : 0.0) / (g2 > 0.0 ? g2 : 1.0));
    sxy = _mm_sub_pd(sxy, _mm_mul_pd(f, gxy));
    sz = _mm_sub_sd(sz, _mm_mul_sd(f, gz));
    double *vi = k->v + 3 * i;
    __m128d vxy = _mm_add_pd(_mm_loadu_pd(vi), _mm_mul_pd(w->vh, sxy));
    __m128d vz = _mm_add_sd(_mm_load_sd(vi + 2), _mm_mul_sd(w->vh, sz));
    _mm_storeu_pd(vi, vxy);
    _mm_store_sd(vi + 2, vz);
    *kxy = _mm_add_pd(*kxy, vxy);
    *kz = _mm_add_sd(*kz, vz);
    return g2;
}
#else
/* Vertex i's kick: its springs (this vertex's edges in ascending order, + at an edge's b in
   acc, then - at its a; f4 holds the forces of the edge block from edge f4k0), the shape
   limiter, pressure, body forces and form drag, then v += h a, added to vk. Returns |g_i|^2. */
LAVA_MH_INLINE double blob_kick_vertex(const blob_kick *k, uint32_t i, uint32_t f4k0,
                                       double vk[3])
{
    const lava_mh_template *t = k->t;
    const uint32_t *es = t->edge_start, *eb = t->edges + 1;
    double *restrict acc = k->acc;
    const double *restrict f4 = k->f4;
    const double *c = k->c, *M = k->M, *vm = k->vm, *tether = k->tether;
    double *gi = k->g + 3 * i;
    const double *xi = k->p + 3 * i;
    double *ai = acc + 4 * (size_t)i;
    if (!k->gathered)
        blob_gather(k->n4, t->vface + LAVA_MH_RING * i, gi);
    double sx = ai[0], sy = ai[1], sz = ai[2];
    ai[0] = ai[1] = ai[2] = 0.0;
    for (uint32_t e = es[i]; e < es[i + 1]; e++) {
        const double *fk = f4 + 4 * (size_t)(e - f4k0);
        double *aj = acc + 4 * (size_t)eb[2 * e];
        sx -= fk[0];
        sy -= fk[1];
        sz -= fk[2];
        aj[0] += fk[0];
        aj[1] += fk[1];
        aj[2] += fk[2];
    }
    /* Shape limiter: free within LIMIT of the blob's best-fit sphere (ripples, squash),
       pulled back beyond it, so the blob stays a star-shaped squashed sphere however it
       is loaded (the collision test relies on that). */
    const double *q = t->rest + 3 * i;
    double dx = c[0] + M[0] * q[0] + M[1] * q[1] + M[2] * q[2] - xi[0];
    double dy = c[1] + M[3] * q[0] + M[4] * q[1] + M[5] * q[2] - xi[1];
    double dz = c[2] + M[6] * q[0] + M[7] * q[1] + M[8] * q[2] - xi[2];
    double d2 = dx * dx + dy * dy + dz * dz;
    if (d2 > k->lim2) {
        double d = sqrt(d2), f = k->kshape * (d - k->lim) / d;
        sx += f * dx;
        sy += f * dy;
        sz += f * dz;
    }
    sx += k->pc * gi[0] + tether[0];
    sy += k->pc * gi[1] + tether[1] + (k->buoy[i] + k->stretch * (xi[1] - c[1]));
    sz += k->pc * gi[2] + tether[2];
    /* Drag on the mean velocity's component along the unit normal g/|g|, pushed along
       that normal: FORM_DRAG (g.vm) g / |g|^2 where g.vm > 0 (no square root needed). */
    double g2 = gi[0] * gi[0] + gi[1] * gi[1] + gi[2] * gi[2];
    double gv = gi[0] * vm[0] + gi[1] * vm[1] + gi[2] * vm[2];
    double f = k->form * (gv > 0.0 ? gv : 0.0) / (g2 > 0.0 ? g2 : 1.0);
    sx -= f * gi[0];
    sy -= f * gi[1];
    sz -= f * gi[2];
    double *vi = k->v + 3 * i;
    vi[0] += k->h * sx;
    vi[1] += k->h * sy;
    vi[2] += k->h * sz;
    vk[0] += vi[0];
    vk[1] += vi[1];
    vk[2] += vi[2];
    return g2;
}
#endif

/* The forces, and the kick v += h a with it, in named steps: fit, pressure, the kick's
   constants, then vertex by vertex (edge forces a block of vertices' edges at a time, a
   scratch that stays in the cache). vk gets the summed velocity after the kick and *g2sum the
   summed |g|^2 (for the breathing dashpot). */
static void blob_forces(lava_sim *s, lava_mh_blob *b, double h, double vk[3], double *g2sum)
{
    const lava_mh_template *t = &s->tpl;
    const uint32_t n = t->vertex_count;
    blob_kick k;
    k.t = t;
    k.p = b->p;
    k.g = b->g;
    k.v = b->v;
    k.buoy = b->buoy;
    k.h = h;
    double *n4 = s->work;
    k.n4 = n4;
    k.acc = n4 + 4 * ((size_t)t->face_count + 1);
    k.f4 = k.acc + 4 * (size_t)n;
    blob_fit(s, b, k.c, k.vm, k.M, &k.r);
    k.pc = blob_pressure(s, b, k.c, k.r, n4, &k.gathered);
    blob_kick_setup(s, b, &k);
    /* A copy whose address never leaves this function: the calls above were handed pointers
       into k, so the compiler must assume every store through acc or v may change it, and
       reload its fields in the vertex loop; the copy's stay in registers. */
    const blob_kick kc = k;
    const uint32_t *es = t->edge_start;
    double g2all = 0.0;
    uint32_t f4k0 = 0;
#ifdef __SSE2__
    const blob_kick_sse w = blob_kick_lanes(&kc);
    __m128d kxy = _mm_loadu_pd(vk), kz = _mm_load_sd(vk + 2);
#endif
    for (uint32_t i = 0; i < n; i++) {
        if (i % LAVA_MH_EDGE_BLOCK == 0) {
            uint32_t i1 = i + LAVA_MH_EDGE_BLOCK < n ? i + LAVA_MH_EDGE_BLOCK : n;
            blob_edge_forces(t, kc.p, kc.M, kc.r, kc.ke, kc.kd, es[i], es[i1], kc.f4);
            f4k0 = es[i];
        }
#ifdef __SSE2__
        g2all += blob_kick_vertex_sse(&kc, &w, i, f4k0, &kxy, &kz);
#else
        g2all += blob_kick_vertex(&kc, i, f4k0, vk);
#endif
    }
#ifdef __SSE2__
    _mm_storeu_pd(vk, kxy);
    _mm_store_sd(vk + 2, kz);
#endif
    *g2sum = g2all;
}

/* The rest of the step after the kick (vm: the mean velocity after it, summed; g2: the
   summed |g|^2). */
static void blob_integrate(lava_sim *s, lava_mh_blob *b, double h, double vm[3], double g2)
{
    const lava_mh_template *t = &s->tpl;
    const uint32_t n = t->vertex_count;
    double *restrict p = b->p, *restrict v = b->v;
    const double *restrict g = b->g;
    for (int k = 0; k < 3; k++)
        vm[k] /= n;

    /* Damping, each an exact decay or a convex blend, so stable for any h: the edge
       dashpots as pairwise velocity blends (momentum kept), the liquid's drag on the mean
       motion (and the anchor's damping), a weaker drag on motion relative to it, and the
       breathing mode's dashpot as a share of the velocity along the volume gradient. The
       blends keep a uniform velocity and are linear, so they commute with the drags: those
       are applied after them, in the final pass over the vertices. */
    double beta = 0.5 * (1.0 - exp(-2.0 * s->k_damp * s->clamp_share * h));
    if (beta > 0.0) {
        /* Wave by wave (sim.h): the edge order's result, bit for bit, with a wave's edges
           independent of each other, so they overlap in the processor. */
        const uint32_t *we = t->wave_pairs, ne = t->edge_count;
#ifdef __SSE2__
        const __m128d vb = _mm_set1_pd(beta);
        for (uint32_t m = 0; m < ne; m++) {
            double *vi = v + 3 * we[2 * m], *vj = v + 3 * we[2 * m + 1];
            __m128d ixy = _mm_loadu_pd(vi), jxy = _mm_loadu_pd(vj);
            __m128d dxy = _mm_mul_pd(vb, _mm_sub_pd(jxy, ixy));
            double dz = beta * (vj[2] - vi[2]);
            _mm_storeu_pd(vi, _mm_add_pd(ixy, dxy));
            _mm_storeu_pd(vj, _mm_sub_pd(jxy, dxy));
            vi[2] += dz;
            vj[2] -= dz;
        }
#else
        for (uint32_t m = 0; m < ne; m++) {
            double *vi = v + 3 * we[2 * m], *vj = v + 3 * we[2 * m + 1];
            double dx = beta * (vj[0] - vi[0]), dy = beta * (vj[1] - vi[1]),
                   dz = beta * (vj[2] - vi[2]);
            vi[0] += dx; vi[1] += dy; vi[2] += dz;
            vj[0] -= dx; vj[1] -= dy; vj[2] -= dz;
        }
#endif
    }
    double drag = LAVA_MH_DRAG + (b->state != LAVA_MH_FREE ? LAVA_MH_TETHER_DAMP : 0.0);
    const double em = exp(-drag * h), es = exp(-LAVA_MH_SURFACE_DRAG * h);
    /* The breathing rate g.v of the dragged velocities (computed, not stored: the final
       pass drags them again, the same operations, so the same values). */
    double rate = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        const double *vi = v + 3 * i, *gi = g + 3 * i;
        double ux = vm[0] * em + (vi[0] - vm[0]) * es, uy = vm[1] * em + (vi[1] - vm[1]) * es;
        double uz = vm[2] * em + (vi[2] - vm[2]) * es;
        rate += gi[0] * ux + gi[1] * uy + gi[2] * uz;
    }
    double breath = 2.0 * LAVA_MH_PRESSURE_DAMPING * sqrt(3.0 * s->k_pressure);
    double gamma = g2 > 0.0 ? (1.0 - exp(-breath * h)) * rate / g2 : 0.0;

    const double vmax2 = LAVA_MH_MAX_SPEED * LAVA_MH_MAX_SPEED;
#ifdef __SSE2__
    const __m128d vmxy = _mm_loadu_pd(vm), vmz = _mm_load_sd(vm + 2);
    const __m128d vem = _mm_set1_pd(em), ves = _mm_set1_pd(es), vga = _mm_set1_pd(gamma);
    const __m128d vh = _mm_set1_pd(h);
    __m128d loxy = _mm_set1_pd(INFINITY), loz = loxy, hixy = _mm_set1_pd(-INFINITY), hiz = hixy;
    for (uint32_t i = 0; i < n; i++) {
        double *vi = v + 3 * i, *pi = p + 3 * i;
        const double *gi = g + 3 * i;
        __m128d uxy = _mm_add_pd(_mm_mul_pd(vmxy, vem),
                                 _mm_mul_pd(_mm_sub_pd(_mm_loadu_pd(vi), vmxy), ves));
        __m128d uz = _mm_add_sd(_mm_mul_sd(vmz, vem),
                                _mm_mul_sd(_mm_sub_sd(_mm_load_sd(vi + 2), vmz), ves));
        uxy = _mm_sub_pd(uxy, _mm_mul_pd(vga, _mm_loadu_pd(gi)));
        uz = _mm_sub_sd(uz, _mm_mul_sd(vga, _mm_load_sd(gi + 2)));
        __m128d sq = _mm_mul_pd(uxy, uxy);
        double s2 = _mm_cvtsd_f64(sq) + _mm_cvtsd_f64(_mm_unpackhi_pd(sq, sq)) +
                    _mm_cvtsd_f64(_mm_mul_sd(uz, uz));
        if (s2 > vmax2) {
            __m128d f = _mm_set1_pd(LAVA_MH_MAX_SPEED / sqrt(s2));
            uxy = _mm_mul_pd(uxy, f);
            uz = _mm_mul_sd(uz, f);
        }
        _mm_storeu_pd(vi, uxy);
        _mm_store_sd(vi + 2, uz);
        __m128d pxy = _mm_add_pd(_mm_loadu_pd(pi), _mm_mul_pd(vh, uxy));
        __m128d pz = _mm_add_sd(_mm_load_sd(pi + 2), _mm_mul_sd(vh, uz));
        _mm_storeu_pd(pi, pxy);
        _mm_store_sd(pi + 2, pz);
        loxy = _mm_min_pd(pxy, loxy);
        hixy = _mm_max_pd(pxy, hixy);
        loz = _mm_min_sd(pz, loz);
        hiz = _mm_max_sd(pz, hiz);
    }
    _mm_storeu_pd(b->bmin, loxy);
    _mm_store_sd(b->bmin + 2, loz);
    _mm_storeu_pd(b->bmax, hixy);
    _mm_store_sd(b->bmax + 2, hiz);
#else
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t i = 0; i < n; i++) {
        double *vi = v + 3 * i, *pi = p + 3 * i;
        const double *gi = g + 3 * i;
        for (int k = 0; k < 3; k++)
            vi[k] = vm[k] * em + (vi[k] - vm[k]) * es - gamma * gi[k];
        double s2 = vi[0] * vi[0] + vi[1] * vi[1] + vi[2] * vi[2];
        if (s2 > vmax2) {
            double f = LAVA_MH_MAX_SPEED / sqrt(s2);
            vi[0] *= f; vi[1] *= f; vi[2] *= f;
        }
        for (int k = 0; k < 3; k++) {
            pi[k] += h * vi[k];
            lo[k] = pi[k] < lo[k] ? pi[k] : lo[k];
            hi[k] = pi[k] > hi[k] ? pi[k] : hi[k];
        }
    }
    memcpy(b->bmin, lo, sizeof lo);
    memcpy(b->bmax, hi, sizeof hi);
#endif
}

void lava_mh_blob_substep(lava_sim *s, lava_mh_blob *b, double h)
{
    double vm[3] = {0.0, 0.0, 0.0}, g2 = 0.0;
    blob_forces(s, b, h, vm, &g2);
    blob_integrate(s, b, h, vm, g2);
}
