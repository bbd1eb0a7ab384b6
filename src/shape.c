/* Measures of a blob's mesh: pieces by union-find, volume moments by signed tetrahedra, the
   moment ellipsoid by Jacobi rotations. */
#include "shape.h"

#include <math.h>
#include <string.h>

static uint32_t find_root(uint32_t *parent, uint32_t i)
{
    while (parent[i] != i) {
        parent[i] = parent[parent[i]]; /* path halving */
        i = parent[i];
    }
    return i;
}

uint32_t lava_shape_pieces(const uint32_t *idx, uint32_t index_count, uint32_t vertex_count,
                           uint32_t *triangle_piece, uint32_t *vertex_scratch)
{
    uint32_t *parent = vertex_scratch;
    for (uint32_t i = 0; i < vertex_count; i++)
        parent[i] = i;
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        uint32_t a = find_root(parent, idx[t]);
        for (int k = 1; k < 3; k++) {
            uint32_t b = find_root(parent, idx[t + k]);
            if (a != b)
                parent[b] = a;
        }
    }
    /* Number the roots in order of first appearance. */
    uint32_t *label = vertex_scratch + vertex_count, count = 0;
    for (uint32_t i = 0; i < vertex_count; i++)
        label[i] = UINT32_MAX;
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        uint32_t r = find_root(parent, idx[t]);
        if (label[r] == UINT32_MAX)
            label[r] = count++;
        triangle_piece[t / 3] = label[r];
    }
    return count;
}

/* Eigenvalues (descending) and unit eigenvectors (rows of vec) of a symmetric 3x3 matrix. */
static void eigen_symmetric(const double m[3][3], double val[3], double vec[3][3])
{
    double a[3][3], v[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    memcpy(a, m, sizeof a);
    for (int sweep = 0; sweep < 32; sweep++) {
        double off = a[0][1] * a[0][1] + a[0][2] * a[0][2] + a[1][2] * a[1][2];
        if (off < 1e-30 * (a[0][0] * a[0][0] + a[1][1] * a[1][1] + a[2][2] * a[2][2]) ||
            off == 0.0)
            break;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                if (a[p][q] == 0.0)
                    continue;
                double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < 3; k++) { /* a = J^T a J for the rotation J(p, q) */
                    double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; k++) {
                    double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; k++) {
                    double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
    }
    int order[3] = {0, 1, 2};
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (a[order[j]][order[j]] > a[order[i]][order[i]]) {
                int t = order[i];
                order[i] = order[j];
                order[j] = t;
            }
    for (int i = 0; i < 3; i++) {
        val[i] = a[order[i]][order[i]];
        for (int k = 0; k < 3; k++)
            vec[i][k] = v[k][order[i]];
    }
}

int lava_shape_measure(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                       const uint32_t *triangle_piece, uint32_t piece, lava_shape *out)
{
    memset(out, 0, sizeof *out);
    double ref[3] = {0, 0, 0};
    int have_ref = 0;
    double vol = 0, first[3] = {0, 0, 0}, second[3][3] = {{0}};
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        if (triangle_piece && triangle_piece[t / 3] != piece)
            continue;
        if (!have_ref) {
            for (int k = 0; k < 3; k++)
                ref[k] = v[idx[t]].position[k];
            have_ref = 1;
        }
        double p[3][3];
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++) {
                double x = v[idx[t + j]].position[k];
                p[j][k] = x - ref[k]; /* about a nearby point: moments without cancellation */
                lo[k] = x < lo[k] ? x : lo[k];
                hi[k] = x > hi[k] ? x : hi[k];
            }
        double six = p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1]) -
                     p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0]) +
                     p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0]);
        double tv = six / 6.0, s[3];
        vol += tv;
        for (int k = 0; k < 3; k++) {
            s[k] = p[0][k] + p[1][k] + p[2][k];
            first[k] += tv * s[k] / 4.0;
        }
        /* Tetrahedron (0, a, b, c): integral of x x^T = V / 20 (sum p p^T + s s^T). */
        for (int i = 0; i < 3; i++)
            for (int k = 0; k < 3; k++)
                second[i][k] += tv / 20.0 *
                                (p[0][i] * p[0][k] + p[1][i] * p[1][k] + p[2][i] * p[2][k] +
                                 s[i] * s[k]);
    }
    if (!(vol > 0.0))
        return -1;
    double c[3], m[3][3];
    for (int k = 0; k < 3; k++)
        c[k] = first[k] / vol;
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            m[i][k] = second[i][k] - vol * c[i] * c[k];
    double val[3];
    eigen_symmetric(m, val, out->axis);
    out->volume = vol;
    for (int k = 0; k < 3; k++) {
        out->centre[k] = c[k] + ref[k];
        out->axes[k] = sqrt(fmax(5.0 * val[k] / vol, 0.0));
    }
    out->mean_radius = cbrt(out->axes[0] * out->axes[1] * out->axes[2]);
    out->height = hi[1] - lo[1];
    out->width = fmax(hi[0] - lo[0], hi[2] - lo[2]);
    if (!(out->axes[2] > 0.0))
        return 0;
    /* Distance of each triangle's corners from the ellipsoid, each weighted by a third of the
       triangle's area. */
    double sum = 0, area = 0;
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        if (triangle_piece && triangle_piece[t / 3] != piece)
            continue;
        const float *a = v[idx[t]].position, *b = v[idx[t + 1]].position,
                    *d = v[idx[t + 2]].position;
        double u[3], w[3];
        for (int k = 0; k < 3; k++) {
            u[k] = (double)b[k] - a[k];
            w[k] = (double)d[k] - a[k];
        }
        double n0 = u[1] * w[2] - u[2] * w[1], n1 = u[2] * w[0] - u[0] * w[2],
               n2 = u[0] * w[1] - u[1] * w[0];
        double ta = 0.5 * sqrt(n0 * n0 + n1 * n1 + n2 * n2);
        for (int j = 0; j < 3; j++) {
            const float *x = v[idx[t + j]].position;
            double q[3] = {x[0] - out->centre[0], x[1] - out->centre[1], x[2] - out->centre[2]};
            double r2 = 0, e2 = 0;
            for (int i = 0; i < 3; i++) {
                double qi = q[0] * out->axis[i][0] + q[1] * out->axis[i][1] +
                            q[2] * out->axis[i][2];
                r2 += qi * qi;
                e2 += qi * qi / (out->axes[i] * out->axes[i]);
            }
            double dist = e2 > 0 ? sqrt(r2) * (1.0 - 1.0 / sqrt(e2)) : 0.0;
            sum += ta / 3.0 * dist * dist;
        }
        area += ta;
    }
    out->rms = area > 0 ? sqrt(sum / area) : 0.0;
    return 0;
}
