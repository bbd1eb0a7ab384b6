/* Mesh backend: blob against blob. Bounding boxes, then the report's 20 icosahedron planes, then
   the fine face under the vertex (found in O(1) from the ray out of the blob's own centre). */
#include "sim.h"

#include <math.h>
#include <string.h>
#ifdef __SSE2__
#include <emmintrin.h>
#endif

static void col_sub(double *r, const double *a, const double *b)
{
    r[0] = a[0] - b[0];
    r[1] = a[1] - b[1];
    r[2] = a[2] - b[2];
}

static double col_dot(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void col_cross(double *r, const double *a, const double *b)
{
    r[0] = a[1] * b[2] - a[2] * b[1];
    r[1] = a[2] * b[0] - a[0] * b[2];
    r[2] = a[0] * b[1] - a[1] * b[0];
}

/* The frame's first part: the blob's current centre and the sphere about it through its
   farthest vertex. Every fine face lies in that sphere, and so does every point the depth
   test finds inside (it is inside the cone from the centre to a face, nearer than the face,
   or nearer the centre than the face's mean radius), so a point outside it is outside. */
static void col_sphere(const lava_sim *s, lava_mh_blob *b)
{
    const uint32_t n = s->tpl.vertex_count;
    const double *p = b->p;
    double c[3] = {0, 0, 0};
#ifdef __SSE2__
    /* (x, y) in one register, z in another: the same sums in the same order. */
    __m128d sxy = _mm_setzero_pd(), sz = sxy;
    for (uint32_t i = 0; i < n; i++) {
        sxy = _mm_add_pd(sxy, _mm_loadu_pd(p + 3 * i));
        sz = _mm_add_sd(sz, _mm_load_sd(p + 3 * i + 2));
    }
    _mm_storeu_pd(c, sxy);
    _mm_store_sd(c + 2, sz);
#else
    for (uint32_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++)
            c[k] += p[3 * i + k];
#endif
    for (int k = 0; k < 3; k++)
        c[k] /= n;
    memcpy(b->fc, c, sizeof c);
    double r0 = 0.0, r1 = 0.0; /* two chains of maxima */
    uint32_t i = 0;
    for (; i + 2 <= n; i += 2) {
        const double *x = p + 3 * i;
        double ax = x[0] - c[0], ay = x[1] - c[1], az = x[2] - c[2];
        double bx = x[3] - c[0], by = x[4] - c[1], bz = x[5] - c[2];
        double da = ax * ax + ay * ay + az * az, db = bx * bx + by * by + bz * bz;
        r0 = da > r0 ? da : r0;
        r1 = db > r1 ? db : r1;
    }
    for (; i < n; i++) {
        const double *x = p + 3 * i;
        double ax = x[0] - c[0], ay = x[1] - c[1], az = x[2] - c[2];
        double da = ax * ax + ay * ay + az * az;
        r0 = da > r0 ? da : r0;
    }
    /* A hair larger, for rounding in the tests that rely on it. */
    b->fr = sqrt(r0 > r1 ? r0 : r1) * (1.0 + 1e-12) + 1e-12;
    b->fpad = 0.0;
    b->frame_valid = 1;
}

/* The blob's collision frame: its sphere (if not made yet), and per icosahedron face the plane
   through its three corners plus that plane pushed out to bound the face's whole patch of
   vertices. */
static void col_frame(const lava_sim *s, lava_mh_blob *b)
{
    const lava_mh_template *t = &s->tpl;
    const uint32_t n = t->vertex_count;
    if (b->frame_valid < 1)
        col_sphere(s, b);
    double c[3];
    memcpy(c, b->fc, sizeof c);
    for (int f = 0; f < 20; f++) {
        double A[3], B[3], C[3], nrm[3];
        col_sub(A, b->p + 3 * t->ico_faces[f][0], c);
        col_sub(B, b->p + 3 * t->ico_faces[f][1], c);
        col_sub(C, b->p + 3 * t->ico_faces[f][2], c);
        col_sub(b->fe0[f], B, A);
        col_sub(b->fe1[f], C, A);
        memcpy(b->fa[f], A, sizeof A);
        col_cross(nrm, b->fe0[f], b->fe1[f]);
        double l = sqrt(col_dot(nrm, nrm));
        if (l > 0.0) {
            nrm[0] /= l; nrm[1] /= l; nrm[2] /= l;
        }
        memcpy(b->fn[f], nrm, sizeof nrm);
        b->fd[f] = col_dot(nrm, A);
        b->fdi[f] = b->fd[f];
        double d00 = col_dot(b->fe0[f], b->fe0[f]), d01 = col_dot(b->fe0[f], b->fe1[f]);
        double d11 = col_dot(b->fe1[f], b->fe1[f]), det = d00 * d11 - d01 * d01;
        b->fden[f][0] = d00;
        b->fden[f][1] = d01;
        b->fden[f][2] = d11;
        b->fden[f][3] = fabs(det) > 1e-30 ? 1.0 / det : 0.0;
    }
    /* Every plane pushed out to the farthest vertex: the 20 planes then bound the whole blob
       however it is deformed, so "outside one plane" really means outside. (Planes by
       component so the inner loop is two faces a register.) */
    for (int f = 0; f < 20; f++) {
        b->fnx[f] = b->fn[f][0];
        b->fny[f] = b->fn[f][1];
        b->fnz[f] = b->fn[f][2];
    }
#ifdef __SSE2__
    /* The 10 running maxima stay in registers across the vertex loop (the compiler's own
       vectorisation keeps them in memory): the same products, sums and maxima. */
    {
        const double *nx = b->fnx, *ny = b->fny, *nz = b->fnz;
        __m128d m0 = _mm_loadu_pd(b->fdi + 0), m1 = _mm_loadu_pd(b->fdi + 2);
        __m128d m2 = _mm_loadu_pd(b->fdi + 4), m3 = _mm_loadu_pd(b->fdi + 6);
        __m128d m4 = _mm_loadu_pd(b->fdi + 8), m5 = _mm_loadu_pd(b->fdi + 10);
        __m128d m6 = _mm_loadu_pd(b->fdi + 12), m7 = _mm_loadu_pd(b->fdi + 14);
        __m128d m8 = _mm_loadu_pd(b->fdi + 16), m9 = _mm_loadu_pd(b->fdi + 18);
        for (uint32_t i = 0; i < n; i++) {
            const double *q = b->p + 3 * i;
            const __m128d x = _mm_set1_pd(q[0] - c[0]), y = _mm_set1_pd(q[1] - c[1]);
            const __m128d z = _mm_set1_pd(q[2] - c[2]);
#define COL_MAX(m, f)                                                                         \
    m = _mm_max_pd(_mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_loadu_pd(nx + (f)), x),              \
                                         _mm_mul_pd(_mm_loadu_pd(ny + (f)), y)),             \
                              _mm_mul_pd(_mm_loadu_pd(nz + (f)), z)),                        \
                   m)
            COL_MAX(m0, 0); COL_MAX(m1, 2); COL_MAX(m2, 4); COL_MAX(m3, 6); COL_MAX(m4, 8);
            COL_MAX(m5, 10); COL_MAX(m6, 12); COL_MAX(m7, 14); COL_MAX(m8, 16); COL_MAX(m9, 18);
#undef COL_MAX
        }
        _mm_storeu_pd(b->fdi + 0, m0); _mm_storeu_pd(b->fdi + 2, m1);
        _mm_storeu_pd(b->fdi + 4, m2); _mm_storeu_pd(b->fdi + 6, m3);
        _mm_storeu_pd(b->fdi + 8, m4); _mm_storeu_pd(b->fdi + 10, m5);
        _mm_storeu_pd(b->fdi + 12, m6); _mm_storeu_pd(b->fdi + 14, m7);
        _mm_storeu_pd(b->fdi + 16, m8); _mm_storeu_pd(b->fdi + 18, m9);
    }
#else
    double most[20];
    for (int f = 0; f < 20; f++)
        most[f] = b->fdi[f];
    for (uint32_t i = 0; i < n; i++) {
        double x = b->p[3 * i] - c[0], y = b->p[3 * i + 1] - c[1], z = b->p[3 * i + 2] - c[2];
        for (int f = 0; f < 20; f++) {
            double d = b->fnx[f] * x + b->fny[f] * y + b->fnz[f] * z;
            most[f] = d > most[f] ? d : most[f];
        }
    }
    for (int f = 0; f < 20; f++)
        b->fdi[f] = most[f];
#endif
    for (int f = 0; f < 20; f++)
        b->fdi[f] += LAVA_MH_WALL_MARGIN;
    b->frame_valid = 2;
}

/* The 20 planes: outside any (pushed out to bound its patch) means outside the blob. The face
   the ray from the centre (rel, from fc) leaves the icosahedron through names the patch.
   Returns that face, or -1 when the point is outside or no face is in front of the centre. */
static int col_patch(const lava_mh_blob *b, const double rel[3])
{
    int best = -1;
#ifdef __SSE2__
    {
        /* Two faces a register, even faces in the low lane: each lane keeps its first
           largest ratio, and the lanes' winners are merged so the lower face wins a tie,
           which is the face the one-at-a-time loop picks. */
        const __m128d rx = _mm_set1_pd(rel[0]), ry = _mm_set1_pd(rel[1]);
        const __m128d rz = _mm_set1_pd(rel[2]), zero = _mm_setzero_pd(), two = _mm_set1_pd(2.0);
        __m128d out = zero, br = _mm_set1_pd(-INFINITY), bi = _mm_set1_pd(-1.0);
        __m128d idx = _mm_set_pd(1.0, 0.0);
        for (int f = 0; f < 20; f += 2) {
            __m128d sf = _mm_add_pd(_mm_add_pd(_mm_mul_pd(_mm_loadu_pd(b->fnx + f), rx),
                                               _mm_mul_pd(_mm_loadu_pd(b->fny + f), ry)),
                                    _mm_mul_pd(_mm_loadu_pd(b->fnz + f), rz));
            out = _mm_or_pd(out, _mm_cmpgt_pd(sf, _mm_loadu_pd(b->fdi + f)));
            __m128d fd = _mm_loadu_pd(b->fd + f), ratio = _mm_div_pd(sf, fd);
            __m128d take = _mm_and_pd(_mm_cmpgt_pd(fd, zero), _mm_cmpgt_pd(ratio, br));
            br = _mm_or_pd(_mm_and_pd(take, ratio), _mm_andnot_pd(take, br));
            bi = _mm_or_pd(_mm_and_pd(take, idx), _mm_andnot_pd(take, bi));
            idx = _mm_add_pd(idx, two);
        }
        if (_mm_movemask_pd(out))
            return -1;
        double r2[2], i2[2];
        _mm_storeu_pd(r2, br);
        _mm_storeu_pd(i2, bi);
        int i0 = (int)i2[0], i1 = (int)i2[1];
        if (i1 < 0 || (i0 >= 0 && (r2[0] > r2[1] || (r2[0] == r2[1] && i0 < i1))))
            best = i0;
        else
            best = i1;
    }
#else
    double best_ratio = -INFINITY;
    for (int f = 0; f < 20; f++) {
        double sf = col_dot(b->fn[f], rel);
        if (sf > b->fdi[f])
            return -1;
        if (b->fd[f] > 0.0) {
            double ratio = sf / b->fd[f];
            if (ratio > best_ratio) {
                best_ratio = ratio;
                best = f;
            }
        }
    }
#endif
    return best;
}

/* The fine face of patch f under the ray through rel, a first guess: where the ray meets the
   face's plane, in the face's barycentric coordinates, looked up in the template's grid. */
static uint32_t col_first_face(const lava_mh_template *t, const lava_mh_blob *b, int f,
                               const double rel[3])
{
    int n = t->n;
    /* Where the ray meets the face's plane, in the face's barycentric coordinates. */
    double X[3];
    double sf = col_dot(b->fn[f], rel);
    if (sf > 1e-12 * (fabs(b->fd[f]) + 1.0)) {
        double k = b->fd[f] / sf;
        X[0] = rel[0] * k; X[1] = rel[1] * k; X[2] = rel[2] * k;
    } else {
        memcpy(X, rel, sizeof X);
    }
    double w[3];
    col_sub(w, X, b->fa[f]);
    double d20 = col_dot(w, b->fe0[f]), d21 = col_dot(w, b->fe1[f]);
    double u = (b->fden[f][2] * d20 - b->fden[f][1] * d21) * b->fden[f][3];
    double v = (b->fden[f][0] * d21 - b->fden[f][1] * d20) * b->fden[f][3];
    if (!(u >= 0.0)) u = 0.0;
    if (!(v >= 0.0)) v = 0.0;
    if (u + v > 1.0) {
        double sum = u + v;
        u /= sum;
        v /= sum;
    }
    double fi = u * n, fj = v * n;
    int i = (int)fi, j = (int)fj;
    if (i > n - 1) i = n - 1;
    if (j > n - 1 - i) j = n - 1 - i;
    double fu = fi - i, fv = fj - j;
    int down = fu + fv > 1.0 && i + j <= n - 2;
    uint32_t face = t->cell[((size_t)f * n * n + (size_t)(i * n + j)) * 2 + (down ? 1 : 0)];
    return face;
}

/* Walks from that first guess to the fine face the ray really pierces (the surface seen from
   the centre is star-shaped; a deformed patch only shifts which face that is): rel = a x0 +
   b x1 + c x2 with all of a, b, c >= 0. Leaves the face's corners relative to fc in r0..r2,
   the ray's coordinates in co and their triple product in *vol_out; returns its vertices. */
static const uint32_t *col_walk(const lava_mh_template *t, const lava_mh_blob *b,
                                uint32_t face, const double rel[3], double co[3],
                                double *vol_out, double r0[3], double r1[3], double r2[3])
{
    int n = t->n;
    double vol = 0.0;
    const uint32_t *vt = t->faces + 3 * face;
    for (int step = 0; step < 2 * n + 2; step++) {
        vt = t->faces + 3 * face;
        col_sub(r0, b->p + 3 * vt[0], b->fc);
        col_sub(r1, b->p + 3 * vt[1], b->fc);
        col_sub(r2, b->p + 3 * vt[2], b->fc);
        double c12[3], c20[3], c01[3];
        col_cross(c12, r1, r2);
        col_cross(c20, r2, r0);
        col_cross(c01, r0, r1);
        vol = col_dot(r0, c12);
        if (!(vol > 0.0))
            break; /* folded over its centre: no ray answer */
        co[0] = col_dot(rel, c12) / vol;
        co[1] = col_dot(rel, c20) / vol;
        co[2] = col_dot(rel, c01) / vol;
        int m = co[0] <= co[1] ? (co[0] <= co[2] ? 0 : 2) : (co[1] <= co[2] ? 1 : 2);
        if (co[m] >= -1e-9)
            break;
        face = t->face_adj[3 * face + (m + 1) % 3];
    }
    *vol_out = vol;
    return vt;
}

/* Barycentric weights of the foot of x on the fine face (corner x0, edges e0 and e1), for the
   reaction. */
static void col_foot_weights(const double x[3], const double x0[3], const double e0[3],
                             const double e1[3], double weight[3])
{
    double wp[3];
    col_sub(wp, x, x0);
    double a00 = col_dot(e0, e0), a01 = col_dot(e0, e1), a11 = col_dot(e1, e1);
    double b0 = col_dot(wp, e0), b1 = col_dot(wp, e1), det = a00 * a11 - a01 * a01;
    double wb = fabs(det) > 1e-30 ? (a11 * b0 - a01 * b1) / det : 1.0 / 3.0;
    double wc = fabs(det) > 1e-30 ? (a00 * b1 - a01 * b0) / det : 1.0 / 3.0;
    wb = wb < 0.0 ? 0.0 : wb;
    wc = wc < 0.0 ? 0.0 : wc;
    if (wb + wc > 1.0) {
        double sum = wb + wc;
        wb /= sum;
        wc /= sum;
    }
    weight[0] = 1.0 - wb - wc;
    weight[1] = wb;
    weight[2] = wc;
}

double lava_mh_inside_depth(const lava_sim *s, lava_mh_blob *b, const double x[3],
                              double normal[3], uint32_t tri[3], double weight[3])
{
    const lava_mh_template *t = &s->tpl;
    if (b->frame_valid < 2)
        col_frame(s, b);
    double rel[3];
    col_sub(rel, x, b->fc);
    int f = col_patch(b, rel);
    if (f < 0)
        return 0.0; /* outside, or a frame with no face in front of its centre */
    uint32_t face = col_first_face(t, b, f, rel);
    double rl = sqrt(col_dot(rel, rel)), co[3] = {1.0 / 3, 1.0 / 3, 1.0 / 3}, vol = 0.0;
    double r0[3] = {0, 0, 0}, r1[3] = {0, 0, 0}, r2[3] = {0, 0, 0};
    const uint32_t *vt = col_walk(t, b, face, rel, co, &vol, r0, r1, r2);
    const double *x0 = b->p + 3 * vt[0], *x1 = b->p + 3 * vt[1], *x2 = b->p + 3 * vt[2];
    double e0[3], e1[3], nt[3];
    col_sub(e0, x1, x0);
    col_sub(e1, x2, x0);
    col_cross(nt, e0, e1);
    double nl = sqrt(col_dot(nt, nt));
    double depth;
    if (vol > 0.0 && nl > 0.0 && rl > 0.0 && col_dot(nt, rel) > 0.2 * nl * rl) {
        /* Inside when the point is nearer the centre than the face along its ray. */
        if (co[0] + co[1] + co[2] >= 1.0)
            return 0.0;
        nt[0] /= nl; nt[1] /= nl; nt[2] /= nl;
        double d[3];
        col_sub(d, x0, x);
        depth = col_dot(nt, d);
        memcpy(normal, nt, sizeof nt);
    } else {
        /* A folded face (its normal not facing out along the ray) would push the wrong way,
           the report's failure: push out along the ray instead, to the face's mean radius. */
        double rs = (sqrt(col_dot(r0, r0)) + sqrt(col_dot(r1, r1)) + sqrt(col_dot(r2, r2))) / 3.0;
        if (rl > 0.0) {
            normal[0] = rel[0] / rl; normal[1] = rel[1] / rl; normal[2] = rel[2] / rl;
        } else {
            normal[0] = 0.0; normal[1] = 1.0; normal[2] = 0.0;
        }
        depth = rs - rl;
    }
    if (!(depth > 0.0))
        return 0.0;
    col_foot_weights(x, x0, e0, e1, weight);
    tri[0] = vt[0];
    tri[1] = vt[1];
    tri[2] = vt[2];
    return depth;
}

static int col_boxes_overlap(const lava_mh_blob *a, const lava_mh_blob *b, double pad)
{
    for (int k = 0; k < 3; k++)
        if (a->bmin[k] > b->bmax[k] + pad || b->bmin[k] > a->bmax[k] + pad)
            return 0;
    return 1;
}

/* Pushes the vertices of a that are inside b out along b's face normal (capped per pass) and
   stops their approach with an impulse shared with b's face (momentum kept). Returns the count.
   Deep inside b the nearest face may be b's far side, whose normal points back towards b's
   centre: pushed that way the two blobs would pull together until their centres met (and
   there they stay, every vertex on the other's surface). Such a vertex is pushed along the
   line from b's centre to a's instead, the way a must go to part. */
static uint32_t col_push(const lava_sim *s, lava_mh_blob *a, lava_mh_blob *b)
{
    const lava_mh_template *t = &s->tpl;
    const uint32_t n = t->vertex_count;
    double ma = a->volume_full * a->fill / n, mb = b->volume_full * b->fill / n;
    if (!(ma > 0.0) || !(mb > 0.0))
        return 0;
    double wa = 1.0 / ma, wb = 1.0 / mb;
    double edge = fmin(lava_mh_blob_radius(s, a), lava_mh_blob_radius(s, b)) * t->mean_edge;
    double cap = LAVA_MH_PUSH_CAP * edge;
    /* b's sphere, grown by what pushes moved its vertices since it was made. */
    const double rb = b->fr + b->fpad, rb2 = rb * rb;
    double apart[3];
    col_sub(apart, a->fc, b->fc);
    double apart_len = sqrt(col_dot(apart, apart));
    uint32_t count = 0;
    for (uint32_t i = 0; i < n; i++) {
        double *x = a->p + 3 * i;
        if (x[0] < b->bmin[0] || x[0] > b->bmax[0] || x[1] < b->bmin[1] || x[1] > b->bmax[1] ||
            x[2] < b->bmin[2] || x[2] > b->bmax[2])
            continue;
        double dx = x[0] - b->fc[0], dy = x[1] - b->fc[1], dz = x[2] - b->fc[2];
        if (dx * dx + dy * dy + dz * dz > rb2)
            continue;
        double nrm[3], w[3];
        uint32_t tri[3];
        double depth = lava_mh_inside_depth(s, b, x, nrm, tri, w);
        if (depth <= 0.0)
            continue;
        if (apart_len > 1e-9 && col_dot(nrm, apart) < 0.0)
            for (int k = 0; k < 3; k++)
                nrm[k] = apart[k] / apart_len;
        count++;
        double denom = wa + wb * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]);
        /* Position: only the vertex moves (moving b's face too could carry it through b's other
           vertices); capped, so a wrong answer can never fling it. */
        double push = depth < cap ? depth : cap;
        for (int k = 0; k < 3; k++)
            x[k] += push * nrm[k];
        double *va = a->v + 3 * i, vb[3] = {0, 0, 0};
        for (int m = 0; m < 3; m++)
            for (int k = 0; k < 3; k++)
                vb[k] += w[m] * b->v[3 * tri[m] + k];
        double vrel = (va[0] - vb[0]) * nrm[0] + (va[1] - vb[1]) * nrm[1] +
                      (va[2] - vb[2]) * nrm[2];
        /* Stop the approach (a little bounce), and leave what the push could not clear
           parting at a speed that clears it over a few passes (the springs would pull a
           vertex moved alone straight back in). */
        double left = depth - push > 0.0 ? depth - push : 0.0;
        double want = -LAVA_MH_RESTITUTION * (vrel < 0.0 ? vrel : 0.0) +
                      LAVA_MH_SEPARATION * (left + 0.5 * push) / s->contact_dt;
        if (want > LAVA_MH_MAX_SEPARATION)
            want = LAVA_MH_MAX_SEPARATION;
        if (vrel < want) {
            double J = (want - vrel) / denom;
            for (int k = 0; k < 3; k++)
                va[k] += wa * J * nrm[k];
            for (int m = 0; m < 3; m++)
                for (int k = 0; k < 3; k++)
                    b->v[3 * tri[m] + k] -= wb * w[m] * J * nrm[k];
        }
    }
    /* Each vertex moved at most `cap` (once per pair): a's sphere grows by that. */
    if (count)
        a->fpad += cap;
    return count;
}

/* Two blobs whose centres (nearly) coincide: every vertex of each lies on the other's
   surface, so no vertex is found inside and nothing would part them. They are set moving
   apart as wholes, along the line between their centres or, where there is none, along a
   horizontal direction of their own (from their slots: the same every run), momentum kept. */
static void col_part_coincident(const lava_sim *s, lava_mh_blob *a, lava_mh_blob *b,
                                uint32_t i, uint32_t j)
{
    double d[3];
    col_sub(d, a->fc, b->fc);
    double dl = sqrt(col_dot(d, d));
    double near = LAVA_MH_COINCIDENT * fmin(a->fr, b->fr);
    if (dl >= near)
        return;
    if (dl > 1e-9 * near) {
        for (int k = 0; k < 3; k++)
            d[k] /= dl;
    } else {
        double angle = 2.399963229728653 * (double)(i * s->max_blobs + j);  /* golden angle */
        d[0] = cos(angle);
        d[1] = 0.0;
        d[2] = sin(angle);
    }
    const uint32_t n = s->tpl.vertex_count;
    double ma = a->volume_full * a->fill, mb = b->volume_full * b->fill;
    if (!(ma > 0.0) || !(mb > 0.0))
        return;
    double va = 0.0, vb = 0.0;
    for (uint32_t v = 0; v < n; v++) {
        va += col_dot(a->v + 3 * v, d);
        vb += col_dot(b->v + 3 * v, d);
    }
    double parting = (va - vb) / n;
    if (parting >= LAVA_MH_MAX_SEPARATION)
        return;
    /* The relative speed brought to LAVA_MH_MAX_SEPARATION, shared by mass. */
    double dv = LAVA_MH_MAX_SEPARATION - parting;
    double ka = dv * mb / (ma + mb), kb = dv * ma / (ma + mb);
    for (uint32_t v = 0; v < n; v++)
        for (int k = 0; k < 3; k++) {
            a->v[3 * v + k] += ka * d[k];
            b->v[3 * v + k] -= kb * d[k];
        }
}

/* The pairs of live blobs whose boxes overlap, by a sort and sweep along y (the lamp is tall:
   its blobs spread up the bottle), into pairs as slots (i < j); how many. In slot order, i then
   j, as a loop over every pair meets them: the contacts are resolved in that order, and the
   boxes do not move while they are (they are the last move's). */
static uint32_t col_pairs(const lava_sim *s, uint8_t pairs[][2])
{
    uint8_t order[LAVA_MH_MAX_BLOBS];
    uint32_t n = 0, count = 0;
    for (uint32_t i = 0; i < s->max_blobs; i++)
        if (s->blobs[i].alive)
            order[n++] = (uint8_t)i;
    /* By the box's bottom (at most 32: an insertion sort). */
    for (uint32_t i = 1; i < n; i++)
        for (uint32_t k = i; k > 0 && s->blobs[order[k]].bmin[1] < s->blobs[order[k - 1]].bmin[1];
             k--) {
            uint8_t t = order[k];
            order[k] = order[k - 1];
            order[k - 1] = t;
        }
    for (uint32_t a = 0; a < n; a++) {
        const lava_mh_blob *ba = &s->blobs[order[a]];
        for (uint32_t b = a + 1; b < n && s->blobs[order[b]].bmin[1] <= ba->bmax[1]; b++) {
            if (!col_boxes_overlap(ba, &s->blobs[order[b]], 0.0))
                continue;
            uint8_t i = order[a] < order[b] ? order[a] : order[b];
            uint8_t j = order[a] < order[b] ? order[b] : order[a];
            /* Into slot order as they come. */
            uint32_t k = count++;
            while (k > 0 &&
                   (pairs[k - 1][0] > i || (pairs[k - 1][0] == i && pairs[k - 1][1] > j))) {
                pairs[k][0] = pairs[k - 1][0];
                pairs[k][1] = pairs[k - 1][1];
                k--;
            }
            pairs[k][0] = i;
            pairs[k][1] = j;
        }
    }
    return count;
}

void lava_mh_collide(lava_sim *s)
{
    for (uint32_t i = 0; i < s->max_blobs; i++)
        s->blobs[i].frame_valid = 0;
    uint8_t pairs[LAVA_MH_MAX_BLOBS * (LAVA_MH_MAX_BLOBS - 1) / 2][2];
    uint32_t count = col_pairs(s, pairs);
    for (uint32_t p = 0; p < count; p++) {
        uint32_t i = pairs[p][0], j = pairs[p][1];
        lava_mh_blob *a = &s->blobs[i], *b = &s->blobs[j];
        /* Both ways, each against the other's frame (built once per substep: the pushes
           move vertices by less than the frame's margin). Spheres apart: no vertex of
           either can be inside the other, and the planes are not needed (yet): until
           they are, no contact moves the blob, so they come out the same later. */
        if (a->frame_valid < 1)
            col_sphere(s, a);
        if (b->frame_valid < 1)
            col_sphere(s, b);
        double dx = a->fc[0] - b->fc[0], dy = a->fc[1] - b->fc[1], dz = a->fc[2] - b->fc[2];
        double reach = a->fr + a->fpad + b->fr + b->fpad;
        if (dx * dx + dy * dy + dz * dz > reach * reach)
            continue;
        if (a->frame_valid < 2)
            col_frame(s, a);
        if (b->frame_valid < 2)
            col_frame(s, b);
        col_part_coincident(s, a, b, i, j);
        uint32_t hits = col_push(s, a, b) + col_push(s, b, a);
        if (!hits)
            continue;
        a->contact_vertices += hits;
        b->contact_vertices += hits;
        if (s->sim_time - s->touch_time[i][j] > LAVA_KIT_RECONTACT)
            s->collisions++;
        s->touch_time[i][j] = s->touch_time[j][i] = s->sim_time;
    }
}
