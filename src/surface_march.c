/* The surface extractor's mesher: marching cubes over the cells the surface passes through,
   seeded from the balls and flood-filled, then each vertex settled across the surface. */
#include "surface_internal.h"

/* The eight corners of the cell with local lowest corner l in brick b (corner c = x | y << 1 |
   z << 2) and its inside mask (bit c set when corner c is inside), or -1 when out of
   memory. */
static int surf_cell_corners(lava_surface *s, surf_brick *b, uint32_t l, surf_ref pc[8])
{
    uint32_t li = l & SURF_BRICK_MASK, lj = (l >> SURF_BRICK_BITS) & SURF_BRICK_MASK,
             lk = l >> (2 * SURF_BRICK_BITS);
    if (li < SURF_BRICK_MASK && lj < SURF_BRICK_MASK && lk < SURF_BRICK_MASK) {
        for (int c = 0; c < 8; c++) {
            pc[c].b = b;
            pc[c].l = l + (uint32_t)((c & 1) + ((c >> 1) & 1) * SURF_BRICK +
                                     (c >> 2) * SURF_BRICK * SURF_BRICK);
        }
    } else {
        /* On the brick's far faces: some corners are the neighbours'. */
        int ci = b->i0 + (int)li, cj = b->j0 + (int)lj, ck = b->k0 + (int)lk;
        for (int c = 0; c < 8; c++) {
            int i = ci + (c & 1), j = cj + ((c >> 1) & 1), k = ck + (c >> 2);
            pc[c].b = lava_surface_brick_at(s, i, j, k);
            if (!pc[c].b)
                return -1;
            pc[c].l = surf_local(i, j, k);
        }
    }
    int mask = 0;
    for (int c = 0; c < 8; c++)
        if (*surf_val(pc[c].b, SURF_F, pc[c].l) > s->level)
            mask |= 1 << c;
    return mask;
}

/* The welded vertex on edge e of a cell, created on first use. Along the edge the field is
   known at both ends with its slope (the gradient along the edge), so the cubic Hermite
   through those four values, a close fit to the smooth kernel sum, places the vertex at its
   root without sampling the balls again (safeguarded Newton inside the sign-change bracket).
   The normal is the analytic gradient: along the edge the fit's slope, across it the corners'
   gradients interpolated; the temperature is the temperature-weighted field's own fit over
   the field. */
static uint32_t surf_edge_vertex(lava_surface *s, int e, const surf_ref pc[8])
{
    int a = s->edge_a[e], d = s->edge_dir[e], b = a | d;
    uint32_t *slot = &pc[a].b->vid[pc[a].l][d >> 1];
    if (*slot != UINT32_MAX)
        return *slot;

    const float *A[SURF_FIELDS], *B[SURF_FIELDS];
    for (int c = 0; c < SURF_FIELDS; c++) {
        A[c] = surf_val(pc[a].b, c, pc[a].l);
        B[c] = surf_val(pc[b].b, c, pc[b].l);
    }
    const surf_brick *ba = pc[a].b;
    uint32_t la = pc[a].l;
    float h = s->h;
    int i = ba->i0 + (int)(la & SURF_BRICK_MASK);
    int j = ba->j0 + (int)((la >> SURF_BRICK_BITS) & SURF_BRICK_MASK);
    int k = ba->k0 + (int)(la >> (2 * SURF_BRICK_BITS));
    float p[3] = {(float)(i * (double)h), (float)(j * (double)h), (float)(k * (double)h)};
    float dv[3] = {(d & 1) ? h : 0.0f, (d & 2) ? h : 0.0f, (d & 4) ? h : 0.0f};
    float ya = *A[SURF_F] - s->level, yb = *B[SURF_F] - s->level;
    float sa = *A[SURF_GX] * dv[0] + *A[SURF_GY] * dv[1] + *A[SURF_GZ] * dv[2];
    float sb = *B[SURF_GX] * dv[0] + *B[SURF_GY] * dv[1] + *B[SURF_GZ] * dv[2];
    /* q(t) = ya + sa t + c2 t^2 + c3 t^3 with q(1) = yb, q'(1) = sb. */
    float c2 = 3.0f * (yb - ya) - 2.0f * sa - sb, c3 = 2.0f * (ya - yb) + sa + sb;
    float lo = 0.0f, hi = 1.0f, ylo = ya;
    float t = ya / (ya - yb);
    if (!(t >= 0.0f && t <= 1.0f))
        t = 0.5f;
    for (int step = 0; step < 2; step++) {
        float q = ya + t * (sa + t * (c2 + t * c3));
        if (q == 0.0f)
            break;
        if ((q > 0.0f) == (ylo > 0.0f)) {
            lo = t;
            ylo = q;
        } else {
            hi = t;
        }
        float dq = sa + t * (2.0f * c2 + 3.0f * t * c3);
        float tn = t - q / dq;
        t = (tn > lo && tn < hi) ? tn : 0.5f * (lo + hi); /* Newton, or bisect when it leaves */
    }
    float x[3], g[3], u = 1.0f - t;
    for (int c = 0; c < 3; c++) {
        x[c] = p[c] + t * dv[c];
        g[c] = u * *A[SURF_GX + c] + t * *B[SURF_GX + c];
    }
    float slope = sa + t * (2.0f * c2 + 3.0f * t * c3);
    float fix = (slope - surf_dot(g, dv)) * s->inv_edge2[d];
    for (int c = 0; c < 3; c++)
        g[c] += fix * dv[c];
    float ua = *A[SURF_TX] * dv[0] + *A[SURF_TY] * dv[1] + *A[SURF_TZ] * dv[2];
    float ub = *B[SURF_TX] * dv[0] + *B[SURF_TY] * dv[1] + *B[SURF_TZ] * dv[2];
    float ta = *A[SURF_T], tb = *B[SURF_T];
    float e2 = 3.0f * (tb - ta) - 2.0f * ua - ub, e3 = 2.0f * (ta - tb) + ua + ub;
    float tsum = ta + t * (ua + t * (e2 + t * e3));
    float f = s->level + ya + t * (sa + t * (c2 + t * c3));
    /* The temperature is the own field's: the contact term taken off F is put back. */
    float o = u * *A[SURF_O] + t * *B[SURF_O];
    if (o > 1.0f)
        f += s->level * (o - 1.0f);
    float n[3] = {-g[0], -g[1], -g[2]};
    float len = sqrtf(surf_dot(n, n));
    float grad_len = isfinite(len) ? len : 0.0f;
    if (!(len > 1e-20f) || !isfinite(len)) {
        /* Flat field (a saddle exactly on the lattice): fall back to the edge, inside to out. */
        float sgn = ya > 0.0f ? 1.0f : -1.0f;
        for (int c = 0; c < 3; c++)
            n[c] = sgn * dv[c];
        len = h * sqrtf((float)((d & 1) + ((d >> 1) & 1) + ((d >> 2) & 1)));
    }
    float inv = 1.0f / len;
    n[0] *= inv;
    n[1] *= inv;
    n[2] *= inv;
    float temp = f > 0.0f ? surf_temperature(tsum / f) : 0.0f;
    uint32_t idx = lava_geometry_push_vertex(s->out, x, n, temp);
    if (s->ball_volume > 0.0) {
        /* The volume's slope with the level needs each vertex's gradient length. */
        size_t at = (size_t)(idx - s->group_v0);
        void *p = s->grad_len;
        if (surf_grow(&p, &s->grad_len_cap, at + 1, sizeof(float)) != 0) {
            surf_fail_oom(s);
        } else {
            s->grad_len = p;
            s->grad_len[at] = grad_len;
        }
    }
    *slot = idx;
    s->rep.vertices++;
    return idx;
}

/* The cell's segments, face by face (see surf_polygonise): next[e] is the crossing that
   follows crossing e (-1 where edge e is not crossed). Returns the number of crossings. */
static int surf_face_links(const lava_surface *s, int mask, const surf_ref pc[8],
                           int next[SURF_EDGES])
{
    for (int e = 0; e < SURF_EDGES; e++)
        next[e] = -1;
    int crossings = 0;
    for (int f = 0; f < 6; f++) {
        const uint8_t *c = s->face_corner[f], *fe = s->face_edge[f];
        int in[4];
        for (int i = 0; i < 4; i++)
            in[i] = (mask >> c[i]) & 1;
        int m = in[0] | in[1] << 1 | in[2] << 2 | in[3] << 3;
        if (m == 0 || m == 15)
            continue;
        int join_in = 0; /* ambiguous face whose inside corners are joined across it */
        if (m == 5 || m == 10) {
            /* Face corners by lattice order: (0,0) and (1,1) are one diagonal. */
            double v[4];
            for (int i = 0; i < 4; i++)
                v[i] = *surf_val(pc[c[i]].b, SURF_F, pc[c[i]].l);
            int side = f & 1;
            /* index of lattice (0,0), (1,0), (1,1), (0,1) in c[] */
            int q0 = 0, q1 = side ? 1 : 3, q2 = 2, q3 = side ? 3 : 1;
            double num = v[q0] * v[q2] - v[q1] * v[q3];
            double den = (v[q0] + v[q2]) - (v[q1] + v[q3]);
            double saddle = num / den;
            join_in = saddle > (double)s->level;
        }
        for (int i = 0; i < 4; i++) {
            if (in[i] || !in[(i + 1) & 3])
                continue; /* edge i enters the inside (corner i out, corner i+1 in) */
            int j;
            if (join_in) {
                j = (i + 3) & 3;
            } else {
                j = (i + 1) & 3;
                while (!(in[j] && !in[(j + 1) & 3]))
                    j = (j + 1) & 3;
            }
            next[fe[i]] = fe[j];
            crossings++;
        }
    }
    return crossings;
}

/* The vertex of cycle cyc (n crossings, vertex ids vid[]) to fan from: the fan whose diagonals
   stray least from the surface (a chord u-v sags from it by about (n_v - n_u).(v - u) / 8)
   and none of which joins two crossings of one face; *best_cost is INFINITY when none will do. */
static int surf_fan_apex(const lava_surface *s, const int *cyc, int n, const uint32_t *vid,
                         float *best_cost)
{
    int apex = 0;
    float best = INFINITY;
    for (int a = 0; a < n && n > 3; a++) {
        int ok = 1;
        float cost = 0.0f;
        const lava_vertex *va = &s->out->vertices[vid[cyc[a]]];
        for (int k = 2; k < n - 1 && ok; k++) {
            int e = cyc[(a + k) % n];
            ok = !(s->edge_faces[cyc[a]] & s->edge_faces[e]);
            const lava_vertex *vb = &s->out->vertices[vid[e]];
            float sag = 0.0f;
            for (int c = 0; c < 3; c++)
                sag += (vb->normal[c] - va->normal[c]) * (vb->position[c] - va->position[c]);
            cost += fabsf(sag);
        }
        if (ok && cost < best) {
            best = cost;
            apex = a;
        }
    }
    *best_cost = best;
    return apex;
}

/* No vertex of this cycle (9 to 12 crossings around a saddle) fans without a diagonal that
   the neighbouring cell could draw too: fans it from a vertex of its own at the cycle's
   centre instead, whose spokes no other cell shares. */
static void surf_fan_centre(lava_surface *s, const int *cyc, int n, const uint32_t *vid)
{
    float p[3] = {0.0f, 0.0f, 0.0f}, nrm[3] = {0.0f, 0.0f, 0.0f}, temp = 0.0f;
    for (int k = 0; k < n; k++) {
        const lava_vertex *v = &s->out->vertices[vid[cyc[k]]];
        for (int c = 0; c < 3; c++) {
            p[c] += v->position[c] / (float)n;
            nrm[c] += v->normal[c];
        }
        temp += v->temperature / (float)n;
    }
    float len = sqrtf(surf_dot(nrm, nrm));
    if (len > 1e-20f && isfinite(len))
        for (int c = 0; c < 3; c++)
            nrm[c] /= len;
    else
        memcpy(nrm, s->out->vertices[vid[cyc[0]]].normal, sizeof nrm);
    uint32_t centre = lava_geometry_push_vertex(s->out, p, nrm, temp);
    s->rep.vertices++;
    for (int k = 0; k < n; k++)
        lava_geometry_push_triangle(s->out, centre, vid[cyc[k]], vid[cyc[(k + 1) % n]]);
    s->rep.triangles += (uint32_t)n;
}

/* Emits the triangles of one cell (marching cubes). On each face the surface runs from a
   crossing entering the inside (going counter-clockwise seen from outside the cube) to the
   next one leaving it, so following these segments from face to face walks each cycle
   counter-clockwise seen from outside the surface. A face with its inside corners on one
   diagonal is decided by the bilinear saddle (asymptotic decider) from its four values
   alone, taken in the face's lattice order, so both cells that share the face split it
   alike and the meshes stay closed. Each cycle is fanned from a vertex none of whose
   diagonals joins two crossings of one face (such a diagonal could be the neighbour's too),
   or, when it has none, from a vertex added at its centre. */
static void surf_polygonise(lava_surface *s, int mask, const surf_ref pc[8])
{
    if (mask == 0 || mask == 0xFF)
        return;
    int next[SURF_EDGES];
    int crossings = surf_face_links(s, mask, pc, next);
    if (crossings == 0)
        return;
    if (s->rep.triangles + (uint32_t)crossings > s->max_triangles) {
        s->rep.flags |= LAVA_SURFACE_CAP_TRIANGLES; /* crossings bounds the triangles */
        s->stop = 1;
        return;
    }
    /* A cycle has at least 3 crossings, so at most crossings / 3 cycles get a centre vertex. */
    if (lava_geometry_reserve(s->out, (uint32_t)(crossings + crossings / 3),
                              3u * (uint32_t)crossings) != 0) {
        surf_fail_oom(s);
        return;
    }
    uint32_t vid[SURF_EDGES];
    for (int e = 0; e < SURF_EDGES; e++)
        vid[e] = UINT32_MAX;
    int done = 0;
    for (int e0 = 0; e0 < SURF_EDGES; e0++) {
        if (next[e0] < 0 || (done >> e0) & 1)
            continue;
        int cyc[SURF_EDGES], n = 0;
        for (int e = e0; !((done >> e) & 1); e = next[e]) {
            done |= 1 << e;
            cyc[n++] = e;
        }
        for (int k = 0; k < n; k++)
            if (vid[cyc[k]] == UINT32_MAX)
                vid[cyc[k]] = surf_edge_vertex(s, cyc[k], pc);
        float best;
        int apex = surf_fan_apex(s, cyc, n, vid, &best);
        if (n > 3 && best == INFINITY) {
            surf_fan_centre(s, cyc, n, vid);
            continue;
        }
        for (int k = 1; k + 1 < n; k++)
            lava_geometry_push_triangle(s->out, vid[cyc[apex]], vid[cyc[(apex + k) % n]],
                                        vid[cyc[(apex + k + 1) % n]]);
        s->rep.triangles += (uint32_t)(n - 2);
    }
}

/* Whether cell (i, j, k) was queued before; marks it when `mark`. -1 when out of memory. */
static int surf_visit(lava_surface *s, int i, int j, int k, int mark)
{
    surf_brick *b = lava_surface_brick_at(s, i, j, k);
    if (!b)
        return -1;
    uint32_t l = surf_local(i, j, k);
    uint64_t bit = 1ull << (l & 63);
    int seen = (b->visited[l >> 6] & bit) != 0;
    if (mark)
        b->visited[l >> 6] |= bit;
    return seen;
}

/* Marks a cell visited and queues it, unless it is already visited, hidden or over the cap. */
static void surf_push(lava_surface *s, int i, int j, int k)
{
    if (j < s->j_min || j > s->j_max)
        return;
    if (s->rep.cells_visited >= s->max_cells) {
        if (surf_visit(s, i, j, k, 0) == 0) {
            s->rep.flags |= LAVA_SURFACE_CAP_CELLS;
            s->stop = 1;
        }
        return;
    }
    void *st = s->stack;
    if (surf_grow(&st, &s->stack_cap, (s->stack_len + 1) * 3, sizeof(int32_t)) != 0) {
        surf_fail_oom(s);
        return;
    }
    s->stack = st;
    if (surf_visit(s, i, j, k, 1) != 0)
        return; /* seen before, or out of memory */
    int32_t *c = &s->stack[s->stack_len * 3];
    c[0] = i;
    c[1] = j;
    c[2] = k;
    s->stack_len++;
    s->rep.cells_visited++;
}

/* Follows the surface from a seed cell over every cell it passes through: the mesh can only
   cross into a neighbour through a shared face whose corners are mixed. */
static void surf_flood(lava_surface *s, int i, int j, int k)
{
    static const int face_bits[6] = {0x55, 0xAA, 0x33, 0xCC, 0x0F, 0xF0};
    static const int face_off[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0},
                                       {0, 1, 0},  {0, 0, -1}, {0, 0, 1}};
    s->stack_len = 0;
    surf_push(s, i, j, k);
    while (s->stack_len > 0 && !s->stop) {
        s->stack_len--;
        const int32_t *c = &s->stack[s->stack_len * 3];
        int ci = c[0], cj = c[1], ck = c[2];
        surf_brick *b = lava_surface_brick_at(s, ci, cj, ck);
        surf_ref pc[8];
        int mask = b ? surf_cell_corners(s, b, surf_local(ci, cj, ck), pc) : -1;
        if (mask < 0)
            return;
        surf_polygonise(s, mask, pc);
        for (int f = 0; f < 6 && !s->stop; f++) {
            int m = mask & face_bits[f];
            if (m != 0 && m != face_bits[f])
                surf_push(s, ci + face_off[f][0], cj + face_off[f][1], ck + face_off[f][2]);
        }
    }
}

/* Steps from the lattice corner nearest a ball's centre along one axis, one corner at a time,
   until the field crosses the threshold (the first crossing bounds the inside region around
   the centre); the four cells around that edge all hold the surface, and the flood starts
   from a visible one unless the surface there was already followed. */
void lava_surface_seed(lava_surface *s, uint32_t bi, float extent)
{
    float c[3] = {s->bx[bi], s->by[bi], s->bz[bi]};
    int8_t way = s->bseed[bi];
    if (way == SURF_SEED_NONE)
        return;
    /* Towards the nearest face of the group's box: the surface is usually nearest that way
       (a flat pool is left through its top, not across its width), so walks stay short. A
       node at the wax's edge goes out past its empty neighbour instead. */
    int axis = 0, dir = 1;
    float best = way == SURF_SEED_NEAREST ? INFINITY : -INFINITY;
    if (way != SURF_SEED_NEAREST) {
        axis = (way - 1) / 2;
        dir = (way - 1) % 2 ? 1 : -1;
    }
    for (int a = 0; a < 3 && way == SURF_SEED_NEAREST; a++) {
        float dlo = c[a] - s->lo[a], dhi = s->hi[a] - c[a];
        if (dlo < best) {
            best = dlo;
            axis = a;
            dir = -1;
        }
        if (dhi < best) {
            best = dhi;
            axis = a;
            dir = 1;
        }
    }
    int p[3];
    for (int a = 0; a < 3; a++)
        p[a] = (int)floor((double)c[a] / s->h + 0.5);
    int hidden = p[1] < s->j_min || p[1] > s->j_max + 1;
    if (hidden) {
        axis = 1; /* centre out of view: walk towards the visible rows */
        dir = p[1] < s->j_min ? 1 : -1;
    }
    float f = surf_corner(s, p[0], p[1], p[2]);
    int inside = f > s->level;
    int max_steps = (int)((extent + 2.0f * s->rmax) / s->h) + 2;
    if (!inside) {
        /* Centre outside (a faint ball, or one at a thin spot): look inwards, within reach. */
        if (!hidden)
            dir = -dir;
        max_steps = (int)(s->rmax / s->h) + 2;
    }
    for (int step = 0; step < max_steps && !s->stop; step++) {
        if (s->rep.cells_visited >= s->max_cells) {
            s->rep.flags |= LAVA_SURFACE_CAP_CELLS;
            s->stop = 1;
            return;
        }
        s->rep.cells_visited++; /* a walk step costs about what a cell does */
        int q[3] = {p[0], p[1], p[2]};
        q[axis] += dir;
        float fq = surf_corner(s, q[0], q[1], q[2]);
        if ((fq > s->level) != inside) {
            /* Edge p-q crosses: the cells around it have lowest corners lo - {0,1}^2 in the
               two other axes. */
            int lo[3] = {p[0], p[1], p[2]};
            if (dir < 0)
                lo[axis] = q[axis];
            for (int v = 0; v < 4; v++) {
                int cell[3] = {lo[0], lo[1], lo[2]};
                int bit = 0;
                for (int a = 0; a < 3; a++)
                    if (a != axis)
                        cell[a] -= (v >> bit++) & 1;
                if (cell[1] < s->j_min || cell[1] > s->j_max)
                    continue;
                if (surf_visit(s, cell[0], cell[1], cell[2], 0) == 0)
                    surf_flood(s, cell[0], cell[1], cell[2]);
                return; /* one visible cell is enough: the flood reaches the others */
            }
            return;
        }
        p[axis] = q[axis];
    }
}

/* Moves the group's vertices (those from v0 on, in triangles from index i0 on) half their
   neighbouring chords' mean sag along their normals. Marching cubes' vertices lie on the
   surface and its facets inside it where it is convex (outside where concave), sagging by
   about (n_v - n_u).(v - u) / 8 at an edge's middle; half that outwards makes the mesh
   straddle the surface instead: the volume's bias halves, so does the largest distance to
   the surface, and every vertex stays within about 0.02 cell of it. */
void lava_surface_settle(lava_surface *s, uint32_t v0, uint32_t i0)
{
    lava_geometry *g = s->out;
    uint32_t nv = g->vertex_count - v0;
    if (nv == 0)
        return;
    void *p = s->sag;
    if (surf_grow(&p, &s->sag_cap, 2 * (size_t)nv, sizeof(float)) != 0) {
        surf_fail_oom(s);
        return;
    }
    s->sag = p;
    memset(s->sag, 0, 2 * (size_t)nv * sizeof(float));
    for (uint32_t i = i0; i + 2 < g->index_count; i += 3)
        for (int k = 0; k < 3; k++) {
            uint32_t a = g->indices[i + k], b = g->indices[i + (k + 1) % 3];
            const lava_vertex *va = &g->vertices[a], *vb = &g->vertices[b];
            float sag = 0.0f;
            for (int c = 0; c < 3; c++)
                sag += (vb->normal[c] - va->normal[c]) * (vb->position[c] - va->position[c]);
            sag *= 0.125f;
            s->sag[2 * (a - v0)] += sag;
            s->sag[2 * (a - v0) + 1] += 1.0f;
            s->sag[2 * (b - v0)] += sag;
            s->sag[2 * (b - v0) + 1] += 1.0f;
        }
    const float lim = 0.05f * s->h;
    for (uint32_t v = 0; v < nv; v++) {
        float d = 0.0f;
        if (s->sag[2 * v + 1] > 0.0f)
            d = 0.5f * s->sag[2 * v] / s->sag[2 * v + 1];
        d = d > lim ? lim : d < -lim ? -lim : d;
        s->sag[2 * v] = d;
        lava_vertex *x = &g->vertices[v0 + v];
        for (int c = 0; c < 3; c++)
            x->position[c] += d * x->normal[c];
    }
    /* A sliver (crossings all but at one corner) may turn over when its vertices move apart:
       the vertices of a triangle facing against its normals go back where they were, for at
       most 8 passes (a facet that faced so before the move, which a pinch between balls can
       make, stays as it was). */
    for (int pass = 0; pass < 8; pass++) {
        int undone = 0;
        for (uint32_t i = i0; i + 2 < g->index_count; i += 3) {
            const uint32_t *t = &g->indices[i];
            const lava_vertex *a = &g->vertices[t[0]], *b = &g->vertices[t[1]],
                              *c = &g->vertices[t[2]];
            float u[3], w[3], n[3], m[3];
            for (int k = 0; k < 3; k++) {
                u[k] = b->position[k] - a->position[k];
                w[k] = c->position[k] - a->position[k];
                m[k] = a->normal[k] + b->normal[k] + c->normal[k];
            }
            n[0] = u[1] * w[2] - u[2] * w[1];
            n[1] = u[2] * w[0] - u[0] * w[2];
            n[2] = u[0] * w[1] - u[1] * w[0];
            if (surf_dot(n, m) > 0.0f)
                continue;
            for (int k = 0; k < 3; k++) {
                float *d = &s->sag[2 * (t[k] - v0)];
                if (*d == 0.0f)
                    continue;
                lava_vertex *x = &g->vertices[t[k]];
                for (int q = 0; q < 3; q++)
                    x->position[q] -= *d * x->normal[q];
                *d = 0.0f;
                undone = 1;
            }
        }
        if (!undone)
            break;
    }
}
