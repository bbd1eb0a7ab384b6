/* Measures of a blob's mesh: pieces by union-find, volume moments by signed tetrahedra, the
   moment ellipsoid by Jacobi rotations; contact by ray parity and the nearest triangle; a
   flat blob's outline as the plane z = z0 cuts it, its moments by Green's theorem. */
#include "shape.h"

#include <math.h>
#include <stdlib.h>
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

/* ---- Contact between two pieces ------------------------------------------------------------ */

/* One piece's triangles (the index of each one's first corner), their bounding boxes, and a
   grid over x and z of the triangles whose boxes reach each cell: the rays run almost along
   y, and the nearest triangle is searched ring by ring around the point. */
typedef struct shape_piece {
    uint32_t *first;
    float (*box)[6];     /* lo x, y, z, hi x, y, z */
    uint32_t count;
    double lo[3], hi[3];
    double cell;         /* cm, the grid's; its corner at (lo x, lo z) */
    int nx, nz;
    uint32_t *cell_start;  /* nx * nz + 1 offsets into cell_items */
    uint32_t *cell_items;  /* triangles (0..count-1) by cell */
    uint32_t *stamp;       /* per triangle, the last ray that tested it: a triangle in several
                              cells is counted once */
    uint32_t ray;
} shape_piece;

#define GRID_MAX_SIDE 256

static int grid_column(const shape_piece *pc, double x, int axis)
{
    int n = axis == 0 ? pc->nx : pc->nz;
    double c = floor((x - pc->lo[axis]) / pc->cell);
    return c < 0 ? 0 : c >= n ? n - 1 : (int)c;
}

/* The triangles into the grid's cells: counted, then placed. */
static int piece_grid(shape_piece *pc)
{
    double span = fmax(pc->hi[0] - pc->lo[0], pc->hi[2] - pc->lo[2]), sum = 0;
    for (uint32_t k = 0; k < pc->count; k++)
        sum += fmax(pc->box[k][3] - pc->box[k][0], pc->box[k][5] - pc->box[k][2]);
    /* About a triangle a cell: fewer to test per ray, few cells per triangle. */
    pc->cell = fmax(fmax(sum / (pc->count ? pc->count : 1), span / GRID_MAX_SIDE), 1e-4);
    pc->nx = (int)fmin(floor((pc->hi[0] - pc->lo[0]) / pc->cell) + 1, GRID_MAX_SIDE);
    pc->nz = (int)fmin(floor((pc->hi[2] - pc->lo[2]) / pc->cell) + 1, GRID_MAX_SIDE);
    size_t cells = (size_t)pc->nx * (size_t)pc->nz;
    pc->cell_start = calloc(cells + 1, sizeof *pc->cell_start);
    pc->stamp = calloc((size_t)pc->count + 1, sizeof *pc->stamp);
    if (!pc->cell_start || !pc->stamp)
        return -1;
    for (int pass = 0; pass < 2; pass++) {
        for (uint32_t k = 0; k < pc->count; k++) {
            const float *b = pc->box[k];
            int x0 = grid_column(pc, b[0], 0), x1 = grid_column(pc, b[3], 0);
            int z0 = grid_column(pc, b[2], 2), z1 = grid_column(pc, b[5], 2);
            for (int z = z0; z <= z1; z++)
                for (int x = x0; x <= x1; x++) {
                    size_t c = (size_t)z * pc->nx + x;
                    if (pass == 0)
                        pc->cell_start[c + 1]++;
                    else
                        pc->cell_items[pc->cell_start[c]++] = k;
                }
        }
        if (pass == 0) {
            for (size_t c = 0; c < cells; c++)
                pc->cell_start[c + 1] += pc->cell_start[c];
            pc->cell_items = malloc(((size_t)pc->cell_start[cells] + 1) *
                                    sizeof *pc->cell_items);
            if (!pc->cell_items)
                return -1;
        }
    }
    /* Placing moved each start to the next cell's: back by one cell. */
    for (size_t c = cells; c > 0; c--)
        pc->cell_start[c] = pc->cell_start[c - 1];
    pc->cell_start[0] = 0;
    return 0;
}

static int piece_gather(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                        const uint32_t *triangle_piece, uint32_t piece, shape_piece *out)
{
    memset(out, 0, sizeof *out);
    for (int k = 0; k < 3; k++) {
        out->lo[k] = INFINITY;
        out->hi[k] = -INFINITY;
    }
    uint32_t n = 0;
    for (uint32_t t = 0; t + 2 < index_count; t += 3)
        n += !triangle_piece || triangle_piece[t / 3] == piece;
    out->first = malloc(((size_t)n + 1) * sizeof *out->first);
    out->box = malloc(((size_t)n + 1) * sizeof *out->box);
    if (!out->first || !out->box)
        return -1;
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        if (triangle_piece && triangle_piece[t / 3] != piece)
            continue;
        float *b = out->box[out->count];
        out->first[out->count++] = t;
        for (int k = 0; k < 3; k++) {
            b[k] = INFINITY;
            b[3 + k] = -INFINITY;
        }
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++) {
                float x = v[idx[t + j]].position[k];
                b[k] = x < b[k] ? x : b[k];
                b[3 + k] = x > b[3 + k] ? x : b[3 + k];
            }
        for (int k = 0; k < 3; k++) {
            out->lo[k] = fmin(out->lo[k], b[k]);
            out->hi[k] = fmax(out->hi[k], b[3 + k]);
        }
    }
    return out->count ? piece_grid(out) : 0;
}

static void piece_free(shape_piece *p)
{
    free(p->first);
    free(p->box);
    free(p->cell_start);
    free(p->cell_items);
    free(p->stamp);
}

static void sub3(const double a[3], const double b[3], double out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = a[k] - b[k];
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static void corner(const lava_vertex *v, uint32_t i, double out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = v[i].position[k];
}

/* Rays up and down the glass, tilted off the axes and the lattice's planes, on which a
   surface's vertices and edges may lie: a ray through an edge or a vertex would count it
   twice or not at all. */
static const double contact_rays[2][3] = {{0.0137, 1.0, 0.0211}, {-0.0173, -1.0, 0.0119}};

/* Whether the ray from p along dir crosses triangle k of the piece, and where: *along, in
   lengths of dir. */
static int ray_hits(const lava_vertex *v, const uint32_t *idx, const shape_piece *pc, uint32_t k,
                    const double p[3], const double dir[3], double *along)
{
    const float *b = pc->box[k];
    double y0 = dir[1] > 0 ? fmax(b[1], p[1]) : b[1];
    double y1 = dir[1] > 0 ? b[4] : fmin(b[4], p[1]);
    if (y0 > y1)
        return 0;
    /* Where the ray is in x and z over the triangle's heights: cheap rejection. */
    for (int c = 0; c < 3; c += 2) {
        double slope = dir[c] / dir[1];
        double xa = p[c] + slope * (y0 - p[1]), xb = p[c] + slope * (y1 - p[1]);
        if (fmax(xa, xb) < b[c] || fmin(xa, xb) > b[3 + c])
            return 0;
    }
    /* Moller-Trumbore. */
    const uint32_t t = pc->first[k];
    double a[3], e1[3], e2[3], q1[3], q2[3], pv[3], tv[3], qv[3];
    corner(v, idx[t], a);
    corner(v, idx[t + 1], q1);
    corner(v, idx[t + 2], q2);
    sub3(q1, a, e1);
    sub3(q2, a, e2);
    cross3(dir, e2, pv);
    double det = dot3(e1, pv);
    if (det == 0.0)
        return 0;
    sub3(p, a, tv);
    double u = dot3(tv, pv) / det;
    if (u < 0.0 || u > 1.0)
        return 0;
    cross3(tv, e1, qv);
    double w = dot3(dir, qv) / det;
    if (w < 0.0 || u + w > 1.0)
        return 0;
    *along = dot3(e2, qv) / det;
    return *along > 0.0;
}

/* Times the ray from p along dir (its y component +-1) crosses the piece's triangles: those
   in the cells the ray passes over within the piece's heights; *nearest: how far the first
   crossing is from p (INFINITY if none). */
static uint32_t ray_crossings(const lava_vertex *v, const uint32_t *idx, shape_piece *pc,
                              const double p[3], const double dir[3], double *nearest)
{
    *nearest = INFINITY;
    double y0 = dir[1] > 0 ? fmax(pc->lo[1], p[1]) : pc->lo[1];
    double y1 = dir[1] > 0 ? pc->hi[1] : fmin(pc->hi[1], p[1]);
    if (y0 > y1)
        return 0;
    int range[3][2];
    for (int c = 0; c < 3; c += 2) {
        double slope = dir[c] / dir[1];
        double xa = p[c] + slope * (y0 - p[1]), xb = p[c] + slope * (y1 - p[1]);
        if (fmax(xa, xb) < pc->lo[c] || fmin(xa, xb) > pc->hi[c])
            return 0;
        range[c][0] = grid_column(pc, fmin(xa, xb), c);
        range[c][1] = grid_column(pc, fmax(xa, xb), c);
    }
    if (++pc->ray == 0) {
        memset(pc->stamp, 0, (size_t)pc->count * sizeof *pc->stamp);
        pc->ray = 1;
    }
    uint32_t hits = 0;
    for (int z = range[2][0]; z <= range[2][1]; z++)
        for (int x = range[0][0]; x <= range[0][1]; x++) {
            size_t c = (size_t)z * pc->nx + x;
            for (uint32_t i = pc->cell_start[c]; i < pc->cell_start[c + 1]; i++) {
                uint32_t k = pc->cell_items[i];
                if (pc->stamp[k] == pc->ray)
                    continue;
                pc->stamp[k] = pc->ray;
                double along;
                if (ray_hits(v, idx, pc, k, p, dir, &along)) {
                    hits++;
                    *nearest = along < *nearest ? along : *nearest;
                }
            }
        }
    *nearest *= sqrt(dot3(dir, dir));
    return hits;
}

double lava_shape_triangle_distance2(const double p[3], const double a[3], const double b[3],
                                     const double c[3])
{
    double ab[3], ac[3], ap[3], bp[3], cp[3], q[3];
    sub3(b, a, ab);
    sub3(c, a, ac);
    sub3(p, a, ap);
    double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
    double s = 0.0, t = 0.0;
    if (d1 <= 0.0 && d2 <= 0.0)
        goto done;
    sub3(p, b, bp);
    double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    if (d3 >= 0.0 && d4 <= d3) {
        s = 1.0;
        goto done;
    }
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        s = d1 / (d1 - d3);
        goto done;
    }
    sub3(p, c, cp);
    double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    if (d6 >= 0.0 && d5 <= d6) {
        t = 1.0;
        goto done;
    }
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        t = d2 / (d2 - d6);
        goto done;
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
        double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        s = 1.0 - w;
        t = w;
        goto done;
    }
    double denom = 1.0 / (va + vb + vc);
    s = vb * denom;
    t = vc * denom;
done:
    for (int k = 0; k < 3; k++)
        q[k] = a[k] + s * ab[k] + t * ac[k] - p[k];
    return dot3(q, q);
}

/* Squared distance from p to triangle k of the piece, or `best` when its box is no nearer. */
static double triangle_nearer(const lava_vertex *v, const uint32_t *idx, const shape_piece *pc,
                              uint32_t k, const double p[3], double best)
{
    const float *b = pc->box[k];
    double gap = 0.0;
    for (int c = 0; c < 3; c++) {
        double below = b[c] - p[c], above = p[c] - b[3 + c];
        double d = below > 0.0 ? below : above > 0.0 ? above : 0.0;
        gap += d * d;
    }
    if (gap >= best)
        return best;
    const uint32_t t = pc->first[k];
    double a[3], q1[3], q2[3];
    corner(v, idx[t], a);
    corner(v, idx[t + 1], q1);
    corner(v, idx[t + 2], q2);
    double d2 = lava_shape_triangle_distance2(p, a, q1, q2);
    return d2 < best ? d2 : best;
}

/* Distance from p (within the piece's box) to the piece's nearest triangle, known to be at
   most `within`: the grid's cells ring by ring around p's, until a ring is farther than the
   nearest found (a triangle outside the rings seen lies at least their reach away in x or
   z). */
static double nearest_triangle(const lava_vertex *v, const uint32_t *idx, const shape_piece *pc,
                               const double p[3], double within)
{
    double best = within * within;
    int px = grid_column(pc, p[0], 0), pz = grid_column(pc, p[2], 2);
    int rings = pc->nx > pc->nz ? pc->nx : pc->nz;
    for (int ring = 0; ring <= rings; ring++) {
        double reach = (ring - 1) * pc->cell;
        if (ring > 0 && reach > 0 && reach * reach >= best)
            break;
        for (int z = pz - ring; z <= pz + ring; z++)
            for (int x = px - ring; x <= px + ring; x++) {
                if (x < 0 || z < 0 || x >= pc->nx || z >= pc->nz ||
                    (abs(x - px) != ring && abs(z - pz) != ring))
                    continue;
                size_t c = (size_t)z * pc->nx + x;
                for (uint32_t i = pc->cell_start[c]; i < pc->cell_start[c + 1]; i++)
                    best = triangle_nearer(v, idx, pc, pc->cell_items[i], p, best);
            }
    }
    return sqrt(best);
}

static int by_index(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

/* The deepest a vertex of `in` within [lo, hi] lies inside `of`; NAN when out of memory. */
static double deepest_inside(const lava_vertex *v, const uint32_t *idx, const shape_piece *in,
                             shape_piece *of, const double lo[3], const double hi[3])
{
    uint32_t *cand = malloc((3 * (size_t)in->count + 1) * sizeof *cand), n = 0;
    if (!cand)
        return NAN;
    for (uint32_t k = 0; k < in->count; k++)
        for (int j = 0; j < 3; j++) {
            uint32_t i = idx[in->first[k] + j];
            const float *x = v[i].position;
            if (x[0] >= lo[0] && x[0] <= hi[0] && x[1] >= lo[1] && x[1] <= hi[1] &&
                x[2] >= lo[2] && x[2] <= hi[2])
                cand[n++] = i;
        }
    /* A vertex is shared by about six triangles: test it once. In index order, vertices
       follow one another over the surface, and a vertex's depth is at most the last one's
       plus the step between them (depth is 1-Lipschitz), or its rays' first crossings: one
       that cannot be the deepest is not searched. */
    qsort(cand, n, sizeof *cand, by_index);
    double deepest = 0.0, last_bound = INFINITY, last[3] = {0, 0, 0};
    for (uint32_t k = 0; k < n; k++) {
        if (k > 0 && cand[k] == cand[k - 1])
            continue;
        double p[3], step[3], up, down;
        corner(v, cand[k], p);
        sub3(p, last, step);
        double bound = last_bound + sqrt(dot3(step, step));
        memcpy(last, p, sizeof last);
        if (ray_crossings(v, idx, of, p, contact_rays[0], &up) % 2 == 0 ||
            ray_crossings(v, idx, of, p, contact_rays[1], &down) % 2 == 0) {
            last_bound = 0.0;
            continue;
        }
        bound = fmin(bound, fmin(up, down));
        if (bound <= deepest) {
            last_bound = bound;
            continue;
        }
        double d = nearest_triangle(v, idx, of, p, bound);
        deepest = d > deepest ? d : deepest;
        last_bound = d;
    }
    free(cand);
    return deepest;
}

double lava_shape_contact_depth(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                                const uint32_t *triangle_piece, uint32_t a, uint32_t b)
{
    shape_piece pa = {0}, pb = {0};
    double depth = NAN;
    if (piece_gather(v, idx, index_count, triangle_piece, a, &pa) == 0 &&
        piece_gather(v, idx, index_count, triangle_piece, b, &pb) == 0) {
        double lo[3], hi[3];
        int apart = !pa.count || !pb.count;
        for (int k = 0; k < 3; k++) {
            lo[k] = fmax(pa.lo[k], pb.lo[k]);
            hi[k] = fmin(pa.hi[k], pb.hi[k]);
            apart |= lo[k] > hi[k];
        }
        depth = 0.0;
        if (!apart) {
            double ab = deepest_inside(v, idx, &pa, &pb, lo, hi);
            double ba = deepest_inside(v, idx, &pb, &pa, lo, hi);
            depth = isnan(ab) || isnan(ba) ? NAN : fmax(ab, ba);
        }
    }
    piece_free(&pa);
    piece_free(&pb);
    return depth;
}
