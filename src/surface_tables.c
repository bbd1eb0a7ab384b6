/* The surface extractor's tables: the generation-stamped hash tables' growth, and the cube's
   edge and face tables that marching cubes walks instead of case tables. */
#include "surface_internal.h"

/* Doubles the table, rehashing the live slots. */
int lava_surface_table_grow(surf_table *t, uint32_t gen)
{
    uint64_t cap = t->slots ? (uint64_t)t->mask + 1 : 0;
    uint64_t ncap = cap ? cap * 2 : 1024;
    if (ncap > (1ull << 31))
        return -1;
    surf_slot *ns = calloc((size_t)ncap, sizeof *ns);
    if (!ns)
        return -1;
    uint32_t nmask = (uint32_t)(ncap - 1);
    for (uint64_t i = 0; i < cap; i++) {
        const surf_slot *o = &t->slots[i];
        if (o->gen != gen)
            continue;
        uint32_t j = surf_hash(o->key) & nmask;
        while (ns[j].gen == gen)
            j = (j + 1) & nmask;
        ns[j] = *o;
    }
    free(t->slots);
    t->slots = ns;
    t->mask = nmask;
    return 0;
}

/* The edge joining cube corners c0 and c1, or -1. */
static int surf_edge_id(const lava_surface *s, int c0, int c1)
{
    int lo = c0 & c1, d = c0 ^ c1;
    for (int q = 0; q < SURF_EDGES; q++)
        if (s->edge_a[q] == lo && s->edge_dir[q] == d)
            return q;
    return -1;
}

/* Marching cubes without case tables: a cell's surface is the set of closed cycles that its
   faces' segments form (each segment joins two crossing edges of one face), so all a table
   needs is each face's corners in order. Face f = 2 * axis + side; seen from outside the
   cube, its corners go counter-clockwise (about +axis on side 1, -axis on side 0). */
void lava_surface_cube_tables(lava_surface *s)
{
    int n = 0;
    for (int d = 1; d < 8; d <<= 1)
        for (int a = 0; a < 8; a++)
            if ((a & d) == 0) {
                s->edge_a[n] = (uint8_t)a;
                s->edge_dir[n] = (uint8_t)d;
                n++;
            }
    memset(s->edge_faces, 0, sizeof s->edge_faces);
    for (int f = 0; f < 6; f++) {
        int ax = f >> 1, side = f & 1;
        int b = (ax + 1) % 3, c = (ax + 2) % 3;
        static const int bc[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}}; /* about +axis */
        for (int i = 0; i < 4; i++) {
            int k = side ? i : (4 - i) & 3;
            s->face_corner[f][i] =
                (uint8_t)(side << ax | bc[k][0] << b | bc[k][1] << c);
        }
        for (int i = 0; i < 4; i++) {
            int e = surf_edge_id(s, s->face_corner[f][i], s->face_corner[f][(i + 1) & 3]);
            s->face_edge[f][i] = (uint8_t)e;
            s->edge_faces[e] |= (uint8_t)(1 << f);
        }
    }
}
