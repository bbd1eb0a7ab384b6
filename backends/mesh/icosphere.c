/* Mesh backend: the shared unit icosphere (vertices, faces, edges, rest vectors) built as a
   barycentric grid on each icosahedron face, so collisions find the fine face under a point. */
#include "sim.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Grid point (i, j) of a face with n divisions, row-major by i. */
static uint32_t ico_grid_index(int n, int i, int j)
{
    return (uint32_t)(i * (n + 1) - i * (i - 1) / 2 + j);
}

static int ico_cmp_edge(const void *pa, const void *pb)
{
    const uint32_t *a = pa, *b = pb;
    if (a[0] != b[0])
        return a[0] < b[0] ? -1 : 1;
    return a[1] < b[1] ? -1 : a[1] > b[1];
}

static int ico_cmp_u64(const void *pa, const void *pb)
{
    const uint64_t *a = pa, *b = pb;
    return *a < *b ? -1 : *a > *b;
}

static void ico_normalise(double *v)
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    v[0] /= l;
    v[1] /= l;
    v[2] /= l;
}

/* The 12 vertices, 30 edges and 20 outward faces of the unit icosahedron. */
static void ico_base(lava_mh_template *t, double corner[12][3], int edge_id[12][12])
{
    const double phi = (1.0 + sqrt(5.0)) / 2.0;
    const double base[12][3] = {{-1, phi, 0}, {1, phi, 0}, {-1, -phi, 0}, {1, -phi, 0},
                                {0, -1, phi}, {0, 1, phi}, {0, -1, -phi}, {0, 1, -phi},
                                {phi, 0, -1}, {phi, 0, 1}, {-phi, 0, -1}, {-phi, 0, 1}};
    int adj[12][12];
    memset(adj, 0, sizeof adj);
    for (int i = 0; i < 12; i++)
        for (int j = 0; j < 12; j++) {
            double dx = base[i][0] - base[j][0], dy = base[i][1] - base[j][1],
                   dz = base[i][2] - base[j][2];
            adj[i][j] = i != j && fabs(dx * dx + dy * dy + dz * dz - 4.0) < 1e-9;
        }
    for (int i = 0; i < 12; i++) {
        memcpy(corner[i], base[i], sizeof corner[i]);
        ico_normalise(corner[i]);
    }
    int e = 0, f = 0;
    for (int i = 0; i < 12; i++)
        for (int j = i + 1; j < 12; j++) {
            edge_id[i][j] = edge_id[j][i] = -1;
            if (!adj[i][j])
                continue;
            t->ico_edges[e][0] = (uint32_t)i;
            t->ico_edges[e][1] = (uint32_t)j;
            edge_id[i][j] = edge_id[j][i] = e++;
            for (int k = j + 1; k < 12; k++) {
                if (!adj[i][k] || !adj[j][k])
                    continue;
                const double *a = corner[i], *b = corner[j], *c = corner[k];
                double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
                double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
                double nrm[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                                 u[0] * v[1] - u[1] * v[0]};
                double out = nrm[0] * (a[0] + b[0] + c[0]) + nrm[1] * (a[1] + b[1] + c[1]) +
                             nrm[2] * (a[2] + b[2] + c[2]);
                t->ico_faces[f][0] = (uint32_t)i;
                t->ico_faces[f][1] = (uint32_t)(out > 0 ? j : k);
                t->ico_faces[f][2] = (uint32_t)(out > 0 ? k : j);
                f++;
            }
        }
    for (int i = 0; i < 12; i++)
        edge_id[i][i] = -1;
}

/* Id of the vertex k divisions from corner x towards corner y along their ico edge, and its
   position (always computed from the lower corner, so both faces agree bit for bit). */
static uint32_t ico_edge_vertex(const lava_mh_template *t, int edge_id[12][12],
                                double corner[12][3], uint32_t x, uint32_t y, int k)
{
    int n = t->n;
    uint32_t lo = x < y ? x : y, hi = x < y ? y : x;
    int from_lo = x < y ? k : n - k;
    uint32_t id = 12u + (uint32_t)edge_id[lo][hi] * (uint32_t)(n - 1) + (uint32_t)(from_lo - 1);
    double f = (double)from_lo / n, *p = t->rest + 3 * id;
    for (int c = 0; c < 3; c++)
        p[c] = corner[lo][c] + (corner[hi][c] - corner[lo][c]) * f;
    ico_normalise(p);
    return id;
}

/* Sorts the edges into the dashpot's waves (sim.h): wave of an edge = 1 + the latest wave of
   an earlier edge at either of its vertices. Returns 0 or -1. */
static int ico_waves(lava_mh_template *t)
{
    const uint32_t ne = t->edge_count, nv = t->vertex_count;
    uint32_t *last = calloc(nv, sizeof *last), *wave = malloc(ne * sizeof *wave);
    t->wave_edges = malloc(ne * sizeof *t->wave_edges);
    if (!last || !wave || !t->wave_edges) {
        free(last);
        free(wave);
        return -1;
    }
    uint32_t waves = 0;
    for (uint32_t e = 0; e < ne; e++) {
        uint32_t a = t->edges[2 * e], b = t->edges[2 * e + 1];
        uint32_t w = last[a] > last[b] ? last[a] : last[b]; /* last: 1 + wave, 0 = none */
        wave[e] = w;
        last[a] = last[b] = w + 1;
        waves = w + 1 > waves ? w + 1 : waves;
    }
    t->wave_start = calloc((size_t)waves + 1, sizeof *t->wave_start);
    if (!t->wave_start) {
        free(last);
        free(wave);
        return -1;
    }
    for (uint32_t e = 0; e < ne; e++)
        t->wave_start[wave[e] + 1]++;
    for (uint32_t w = 0; w < waves; w++)
        t->wave_start[w + 1] += t->wave_start[w];
    free(last);
    uint32_t *fill = calloc(waves, sizeof *fill);
    if (!fill) {
        free(wave);
        return -1;
    }
    for (uint32_t e = 0; e < ne; e++)
        t->wave_edges[t->wave_start[wave[e]] + fill[wave[e]]++] = e;
    t->wave_count = waves;
    free(fill);
    free(wave);
    t->wave_pairs = malloc(2 * (size_t)ne * sizeof *t->wave_pairs);
    if (!t->wave_pairs)
        return -1;
    for (uint32_t m = 0; m < ne; m++) {
        t->wave_pairs[2 * m] = t->edges[2 * t->wave_edges[m]];
        t->wave_pairs[2 * m + 1] = t->edges[2 * t->wave_edges[m] + 1];
    }
    return 0;
}

/* The template's arrays, zeroed. Returns 0 or -1 (out of memory; the caller frees). */
static int ico_alloc(lava_mh_template *t, int n)
{
    t->rest = calloc(3 * (size_t)t->vertex_count, sizeof *t->rest);
    t->faces = calloc(3 * (size_t)t->face_count, sizeof *t->faces);
    t->edges = calloc(6 * (size_t)t->face_count, sizeof *t->edges);
    t->face_adj = calloc(3 * (size_t)t->face_count, sizeof *t->face_adj);
    t->edge_rest = calloc(3 * (size_t)t->edge_count, sizeof *t->edge_rest);
    t->edge_len = calloc(t->edge_count, sizeof *t->edge_len);
    t->edge_rest_soa = calloc(3 * (size_t)t->edge_count, sizeof *t->edge_rest_soa);
    t->edge_start = calloc((size_t)t->vertex_count + 1, sizeof *t->edge_start);
    t->vface = calloc(LAVA_MH_RING * (size_t)t->vertex_count, sizeof *t->vface);
    t->grid = calloc(20 * (size_t)t->grid_stride, sizeof *t->grid);
    t->cell = calloc(20 * (size_t)n * n * 2, sizeof *t->cell);
    if (!t->rest || !t->faces || !t->edges || !t->face_adj || !t->edge_rest || !t->edge_len ||
        !t->grid || !t->cell || !t->edge_rest_soa || !t->edge_start || !t->vface)
        return -1;
    return 0;
}

/* Vertices: corners, then (n-1) per ico edge, then each face's interior points, each named in
   its ico face's grid. */
static void ico_vertices(lava_mh_template *t, double corner[12][3], int edge_id[12][12])
{
    int n = t->n;
    uint32_t interior = (uint32_t)((n - 1) * (n - 2) / 2);
    for (int f = 0; f < 20; f++) {
        uint32_t A = t->ico_faces[f][0], B = t->ico_faces[f][1], C = t->ico_faces[f][2];
        uint32_t *g = t->grid + (size_t)f * t->grid_stride, local = 0;
        for (int i = 0; i <= n; i++)
            for (int j = 0; j <= n - i; j++) {
                uint32_t id;
                if (i == 0 && j == 0)
                    id = A;
                else if (i == n)
                    id = B;
                else if (j == n)
                    id = C;
                else if (j == 0)
                    id = ico_edge_vertex(t, edge_id, corner, A, B, i);
                else if (i == 0)
                    id = ico_edge_vertex(t, edge_id, corner, A, C, j);
                else if (i + j == n)
                    id = ico_edge_vertex(t, edge_id, corner, B, C, j);
                else {
                    id = 12u + 30u * (uint32_t)(n - 1) + (uint32_t)f * interior + local++;
                    double *p = t->rest + 3 * id;
                    for (int c = 0; c < 3; c++)
                        p[c] = corner[A][c] + (corner[B][c] - corner[A][c]) * i / n +
                               (corner[C][c] - corner[A][c]) * j / n;
                    ico_normalise(p);
                }
                g[ico_grid_index(n, i, j)] = id;
            }
    }

}

/* Faces: per ico face, an "up" and (but on the last diagonal) a "down" triangle per cell,
   both with the ico face's orientation. */
static void ico_fine_faces(lava_mh_template *t)
{
    int n = t->n;
    uint32_t nf = 0;
    memset(t->cell, 0xff, 20 * (size_t)n * n * 2 * sizeof *t->cell);
    for (int f = 0; f < 20; f++) {
        const uint32_t *g = t->grid + (size_t)f * t->grid_stride;
        uint32_t *cell = t->cell + (size_t)f * n * n * 2;
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n - i; j++) {
                uint32_t *tri = t->faces + 3 * nf;
                tri[0] = g[ico_grid_index(n, i, j)];
                tri[1] = g[ico_grid_index(n, i + 1, j)];
                tri[2] = g[ico_grid_index(n, i, j + 1)];
                cell[(i * n + j) * 2] = nf++;
                if (i + j <= n - 2) {
                    tri = t->faces + 3 * nf;
                    tri[0] = g[ico_grid_index(n, i + 1, j)];
                    tri[1] = g[ico_grid_index(n, i + 1, j + 1)];
                    tri[2] = g[ico_grid_index(n, i, j + 1)];
                    cell[(i * n + j) * 2 + 1] = nf++;
                }
            }
    }

}

/* Edges: each face's directed edges a -> b with a < b; a closed, consistently oriented
   surface lists every undirected edge exactly once this way. Sorted. Returns 0 or -1. */
static int ico_edge_list(lava_mh_template *t)
{
    uint32_t ne = 0;
    for (uint32_t f = 0; f < t->face_count; f++)
        for (int k = 0; k < 3; k++) {
            uint32_t a = t->faces[3 * f + k], b = t->faces[3 * f + (k + 1) % 3];
            if (a < b) {
                t->edges[2 * ne] = a;
                t->edges[2 * ne + 1] = b;
                ne++;
            }
        }
    if (ne != t->edge_count)
        return -1;
    qsort(t->edges, ne, 2 * sizeof *t->edges, ico_cmp_edge);
    return 0;
}

/* Face adjacency: the face across a -> b holds b -> a. Keys (a, b, face * 3 + k) sorted.
   Returns 0 or -1. */
static int ico_adjacency(lava_mh_template *t)
{
    size_t nd = 3 * (size_t)t->face_count;
    uint64_t *keys = malloc(nd * sizeof *keys);
    if (!keys)
        return -1;
    for (uint32_t f = 0; f < t->face_count; f++)
        for (int k = 0; k < 3; k++) {
            uint64_t a = t->faces[3 * f + k], b = t->faces[3 * f + (k + 1) % 3];
            keys[3 * f + k] = (a << 44) | (b << 24) | (3 * f + (uint64_t)k);
        }
    qsort(keys, nd, sizeof *keys, ico_cmp_u64);
    for (uint32_t f = 0; f < t->face_count; f++)
        for (int k = 0; k < 3; k++) {
            uint64_t a = t->faces[3 * f + k], b = t->faces[3 * f + (k + 1) % 3];
            uint64_t want = (b << 44) | (a << 24);
            size_t lo = 0, hi = nd;
            while (lo < hi) {
                size_t mid = (lo + hi) / 2;
                if ((keys[mid] & ~0xffffffull) < want)
                    lo = mid + 1;
                else
                    hi = mid;
            }
            if (lo >= nd || (keys[lo] & ~0xffffffull) != want) {
                free(keys);
                return -1;
            }
            t->face_adj[3 * f + k] = (uint32_t)((keys[lo] & 0xffffffull) / 3);
        }
    free(keys);
    return 0;
}

/* Each edge's rest vector and length (and the vectors again by component), the mean edge. */
static void ico_edge_rest(lava_mh_template *t)
{
    uint32_t ne = t->edge_count;
    double sum = 0.0;
    for (uint32_t e = 0; e < ne; e++) {
        const double *a = t->rest + 3 * t->edges[2 * e], *b = t->rest + 3 * t->edges[2 * e + 1];
        double *d = t->edge_rest + 3 * e;
        for (int c = 0; c < 3; c++)
            d[c] = b[c] - a[c];
        t->edge_len[e] = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
        sum += t->edge_len[e];
    }
    t->mean_edge = sum / ne;
    for (uint32_t e = 0; e < ne; e++)
        for (int c = 0; c < 3; c++)
            t->edge_rest_soa[(size_t)c * ne + e] = t->edge_rest[3 * e + c];
}

/* Each vertex's run of edges it is the a of (the edges are sorted by a), and its faces,
   ascending, padded to LAVA_MH_RING. Returns 0, or -1 (out of memory, or a ring too big). */
static int ico_rings(lava_mh_template *t)
{
    uint32_t ne = t->edge_count;
    uint32_t nv = t->vertex_count, *fill = calloc(2 * (size_t)nv, sizeof *fill);
    if (!fill)
        return -1;
    for (size_t m = 0; m < LAVA_MH_RING * (size_t)nv; m++)
        t->vface[m] = t->face_count;
    int ok = 1;
    for (uint32_t e = 0; e < ne; e++) {
        t->edge_start[t->edges[2 * e] + 1]++;
        for (int k = 0; k < 2; k++)
            if (++fill[t->edges[2 * e + k]] > LAVA_MH_RING)
                ok = 0;
    }
    for (uint32_t v = 0; v < nv; v++)
        t->edge_start[v + 1] += t->edge_start[v];
    for (uint32_t f = 0; f < t->face_count; f++)
        for (int k = 0; k < 3; k++) {
            uint32_t v = t->faces[3 * f + k];
            if (fill[nv + v] >= LAVA_MH_RING) {
                ok = 0;
                continue;
            }
            t->vface[LAVA_MH_RING * v + fill[nv + v]++] = f;
        }
    free(fill);
    return ok ? 0 : -1;
}

int lava_mh_template_build(lava_mh_template *t, int level)
{
    memset(t, 0, sizeof *t);
    if (level < 0 || level > 3)
        return -1;
    int n = 1 << level;
    t->level = level;
    t->n = n;
    t->vertex_count = (uint32_t)(10 * n * n + 2);
    t->face_count = (uint32_t)(20 * n * n);
    t->edge_count = (uint32_t)(30 * n * n);
    t->grid_stride = (uint32_t)((n + 1) * (n + 2) / 2);
    double corner[12][3];
    int edge_id[12][12];
    if (ico_alloc(t, n) != 0)
        goto fail;
    ico_base(t, corner, edge_id);
    memcpy(t->rest, corner, sizeof corner);
    ico_vertices(t, corner, edge_id);
    ico_fine_faces(t);
    if (ico_edge_list(t) != 0 || ico_adjacency(t) != 0)
        goto fail;
    ico_edge_rest(t);
    if (ico_rings(t) != 0 || ico_waves(t) != 0)
        goto fail;
    for (uint32_t v = 0; v < t->vertex_count; v++)
        for (int c = 0; c < 3; c++)
            t->rest_mean[c] += t->rest[3 * v + c] / t->vertex_count;
    t->unit_volume = lava_mh_volume(t, t->rest);
    return 0;
fail:
    lava_mh_template_free(t);
    return -1;
}

void lava_mh_template_free(lava_mh_template *t)
{
    free(t->rest);
    free(t->faces);
    free(t->edges);
    free(t->face_adj);
    free(t->edge_rest);
    free(t->edge_len);
    free(t->edge_rest_soa);
    free(t->edge_start);
    free(t->vface);
    free(t->wave_edges);
    free(t->wave_pairs);
    free(t->wave_start);
    free(t->grid);
    free(t->cell);
    memset(t, 0, sizeof *t);
}

double lava_mh_volume(const lava_mh_template *t, const double *p)
{
    /* Relative to the first vertex, so large coordinates lose no precision. */
    const double *o = p;
    double v = 0.0;
    for (uint32_t f = 0; f < t->face_count; f++) {
        const double *a = p + 3 * t->faces[3 * f], *b = p + 3 * t->faces[3 * f + 1],
                     *c = p + 3 * t->faces[3 * f + 2];
        double ax = a[0] - o[0], ay = a[1] - o[1], az = a[2] - o[2];
        double bx = b[0] - o[0], by = b[1] - o[1], bz = b[2] - o[2];
        double cx = c[0] - o[0], cy = c[1] - o[1], cz = c[2] - o[2];
        v += ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx);
    }
    return v / 6.0;
}
