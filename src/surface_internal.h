/* What the surface extractor's files share (private to src/surface*.c): the lattice, the
   generation-stamped hash tables, the field bricks, the blending records and the extractor. */
#ifndef LAVA_SURFACE_INTERNAL_H
#define LAVA_SURFACE_INTERNAL_H

#include "surface.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Lattice coordinates are packed 20 bits per axis into one 64-bit key; balls are limited to
   LAVA_SURFACE_MAX_COORD and cells to >= LAVA_SURFACE_HARD_MIN_CELL, which keeps every cell
   the extractor can reach well inside +-LATTICE_HALF. */
#define LATTICE_HALF (1 << 19)
#define LATTICE_SAFE (LATTICE_HALF - 64)

/* ---- Generation-stamped open-addressing hash tables ----------------------------------------
   A slot is live only when its gen equals the table owner's current generation, so starting a
   new group empties every table in O(1) and memory is kept for the next call. */

typedef struct surf_slot {
    uint64_t key;
    uint32_t gen;
    uint32_t val;
} surf_slot;

typedef struct surf_table {
    surf_slot *slots;
    uint32_t mask;  /* capacity - 1; capacity is a power of two (0 slots: mask unused) */
    uint32_t count; /* live slots in the current generation */
} surf_table;

static inline uint32_t surf_hash(uint64_t k)
{
    k ^= k >> 30; /* splitmix64's finaliser: lattice keys differ in few, structured bits */
    k *= 0xBF58476D1CE4E5B9ull;
    k ^= k >> 27;
    k *= 0x94D049BB133111EBull;
    k ^= k >> 31;
    return (uint32_t)k;
}

/* Doubles the table, rehashing the live slots (surface_tables.c). */
int lava_surface_table_grow(surf_table *t, uint32_t gen);

/* Keeps the load factor under 1/2 so probes stay short. */
static inline int surf_table_reserve(surf_table *t, uint32_t gen)
{
    if (t->slots && (uint64_t)(t->count + 1) * 2 <= (uint64_t)t->mask + 1)
        return 0;
    return lava_surface_table_grow(t, gen);
}

/* Finds key; if absent returns the empty slot where it belongs (*found = 0), which the caller
   may claim with surf_table_claim. Needs a prior surf_table_reserve when claiming. */
static inline surf_slot *surf_table_find(const surf_table *t, uint32_t gen, uint64_t key,
                                         int *found)
{
    uint32_t i = surf_hash(key) & t->mask;
    for (;;) {
        surf_slot *sl = &t->slots[i];
        if (sl->gen != gen) {
            *found = 0;
            return sl;
        }
        if (sl->key == key) {
            *found = 1;
            return sl;
        }
        i = (i + 1) & t->mask;
    }
}

/* Claims the empty slot sl (found by surf_table_find) for key. */
static inline void surf_table_claim(surf_table *t, surf_slot *sl, uint32_t gen, uint64_t key,
                                    uint32_t val)
{
    sl->key = key;
    sl->gen = gen;
    sl->val = val;
    t->count++;
}

/* ---- The extractor -------------------------------------------------------------------------- */

#define SURF_EDGES 12 /* the cube's edges */
#define SURF_BRICK_BITS 3
#define SURF_BRICK (1 << SURF_BRICK_BITS)            /* lattice corners per brick edge */
#define SURF_BRICK_CORNERS (SURF_BRICK * SURF_BRICK * SURF_BRICK)
#define SURF_BRICK_MASK (SURF_BRICK - 1)
/* Bricks one group may fill: max_cells / SURF_CELLS_PER_BRICK + SURF_MIN_BRICKS (31 KB each,
   about 130 MB at the default cap); a real surface passes through hundreds of cells of each
   brick it touches. */
#define SURF_CELLS_PER_BRICK 256
/* Lattice nodes the balls are gathered onto across one widened support
   (options.support_scale; surface_field.c, surf_cluster). */
#define SURF_CLUSTERS_PER_SUPPORT 2.0f
/* A lattice node lighter than this (in balls) is left empty. */
#define SURF_NODE_MIN_WEIGHT 1e-4
/* Seed walks: none (a node inside the wax), towards the group box's nearest face (every
   ball when nothing is known), or 1 + 2 * axis + (towards +axis). */
#define SURF_SEED_NONE 0
#define SURF_SEED_NEAREST (-1)
#define SURF_MIN_BRICKS 64

/* What a brick holds per corner (in blocks of four corners along x, each channel one vector):
   the field and its analytic gradient, and the same of the temperature-weighted field (whose
   ratio to the field is the surface's temperature). */
enum { SURF_F, SURF_GX, SURF_GY, SURF_GZ, SURF_T, SURF_TX, SURF_TY, SURF_TZ, SURF_O, SURF_OX,
       SURF_OY, SURF_OZ, SURF_FIELDS };
/* SURF_O..SURF_OZ: the other blobs' fields near this one, each over its own level (1 on its
   surface); F holds the group's own field less level * max(0, O - 1), so that where another
   blob's field would put a point inside it this one stops there: two touching surfaces meet
   on O = F / level and flatten against each other, neither passing into the other. */
#define SURF_OWN_FIELDS SURF_O /* the channels the march interpolates */

/* A dense SURF_BRICK^3 block of lattice corners, filled in one pass over the balls near it
   the first time anything of the group touches it; corner (i, j, k) lives in the brick of
   (i, j, k) >> SURF_BRICK_BITS, and so do the cell whose lowest corner it is and the output
   vertices on the edges leaving it towards +x, +y, +z. */
typedef struct surf_brick {
    float v[SURF_BRICK_CORNERS / 4][SURF_FIELDS][4]; /* blocks of 4 corners along x */
    uint32_t vid[SURF_BRICK_CORNERS][3]; /* vertex on the edge towards +x, +y, +z */
    uint64_t visited[SURF_BRICK_CORNERS / 64]; /* cells (by lowest corner) already queued */
    int32_t i0, j0, k0;                  /* lowest corner */
    float level;                         /* the level F's contact term was taken at */
    int contact;                         /* whether any corner has O > 1 */
} surf_brick;

/* Channel c of corner l of brick b. */
static inline float *surf_val(surf_brick *b, int c, uint32_t l)
{
    return &b->v[l >> 2][c][l & 3];
}

/* One lattice corner: its brick and index there. */
typedef struct surf_ref {
    surf_brick *b;
    uint32_t l;
} surf_ref;

/* Blending across calls: at most this many merges and splits under way at once (more wait
   for none: they are drawn at once), and how blobs are recognised from one call to the next. */
#define SURF_MAX_FADES 16
#define SURF_MATCH_PROBE 8       /* balls of a blob looked up to find where it went or came from */
#define SURF_MATCH_MIN_TOL 0.005f /* cm: keeps grid keys within LATTICE_HALF */

/* A ball of the call, by position in a flat list over all groups. */
typedef struct surf_flat {
    const lava_ball *ball;
    uint32_t group;
} surf_flat;

/* A merge (`small` joined `big`) or split (`small` left `big`) being blended since `start`;
   a merge follows the joined balls (their positions at the last call) inside `big`. */
typedef struct surf_fade {
    int merge;
    uint32_t big, small;
    double start;
    lava_ball *part;
    uint32_t part_count;
} surf_fade;

/* A ball of a planar group by its place across (surface_sweep.c). */
typedef struct surf_sweep_key {
    float x;
    uint32_t ball;
} surf_sweep_key;

struct lava_surface {
    /* lava_surface_sweep_planar's groups and balls, and its scratch: each ball's axis and
       the balls in order across (surface_sweep.c). */
    lava_metaball_group *sweep_groups;
    uint32_t sweep_group_cap;
    lava_ball *sweep_balls;
    size_t sweep_cap;
    double *sweep_axis;
    struct surf_sweep_key *sweep_key;
    size_t sweep_axis_cap;

    surf_table bricks;  /* brick key -> index into brick[] */
    uint32_t gen;

    surf_brick **brick; /* kept across calls; the first brick_used belong to this group */
    uint32_t brick_used, brick_alloc, brick_slots, brick_limit;
    uint64_t last_key;  /* the brick the previous corner lookup found */
    surf_brick *last;

    /* Current group's balls, sorted by bucket, structure of arrays. */
    float *bx, *by, *bz, *br2, *binv, *bt, *bw; /* bw: weight (balls in a cluster) */
    int8_t *bseed;      /* SURF_SEED_*: whether and which way each ball's seed walks */
    lava_ball *tmp;
    float *tmp_w;
    int8_t *tmp_seed;
    double *node_acc;   /* the lattice the balls are gathered onto (5 sums per node) */
    size_t node_cap;
    uint32_t *tmp_bucket;
    uint32_t ball_cap, ball_count;
    uint32_t *bucket_start; /* nb + 1 prefix sums */
    uint32_t bucket_cap;
    int nx, ny, nz;
    float ox, oy, oz, inv_bs, bs, rmax;
    float lo[3], hi[3]; /* bounding box of the group's centres */

    uint32_t group_balls; /* the group's usable balls (ball_count counts its clusters) */
    uint32_t other_count; /* the other blobs' nodes after the group's own in bx.. (bw: weight
                             over that blob's level) */
    float other_lo[3], other_hi[3];
    float other_rmax;

    /* Contact (with ball_volume): every group's nodes loaded first, so each can see the
       others near it. */
    lava_ball *pre_balls;
    float *pre_w;
    int8_t *pre_seed;
    size_t pre_cap;
    uint32_t *pre_first, *pre_count, *pre_group_balls;
    float *pre_box, *pre_level, *pre_rmax; /* box: lo[3], hi[3] of the nodes' reach */
    size_t pre_group_cap;
    uint32_t *mix_partner_of; /* per group of the call: a bridge's partner, else UINT32_MAX */
    float peak;         /* the group's largest field at a ball's centre (its interior) */

    /* Wax that keeps its volume (options.support_scale, options.ball_volume): the gradient's
       length at each vertex of the group (for the volume's slope), and each blob's solved
       level, sorted by blob id, from the last call ([0]) and for the next one ([1]). */
    float *grad_len;
    size_t grad_len_cap;
    uint32_t group_v0;  /* the group's first vertex in out */
    float support_scale; /* each ball's support radius is drawn this much wider */
    double ball_volume;
    double cells_per_radius; /* small groups' cells are at most their radius over this */
    uint32_t *level_id[2];
    float *level_val[2];
    size_t level_cap[2];
    uint32_t level_count[2];

    int32_t *stack;     /* cells to visit, 3 ints each */
    float *sag;         /* per vertex of the group: summed chord sag, edges counted */
    size_t sag_cap;
    size_t stack_cap, stack_len;

    /* Per call. */
    float h, level;
    double y_lo, y_hi;  /* the visible range (cm) */
    double cell_min;    /* the call's smallest allowed cell */
    float inv_edge2[8]; /* 1 / |edge|^2 by direction bits */
    int j_min, j_max; /* visible cell rows */
    uint32_t max_triangles;
    uint64_t max_cells;
    int stop;
    lava_geometry *out;
    lava_surface_fields *fields; /* options.fields: where each group surfaced is recorded */
    lava_surface_report rep;

    /* Blending across calls (options.blend_time): the last call's groups, the fades under
       way, and this call's composed groups. */
    surf_fade fade[SURF_MAX_FADES];
    uint32_t fade_count;
    int have_prev;
    double prev_time;
    double now;          /* this call's time */
    lava_ball *prev_balls;
    surf_flat *prev_flat, *flat;
    size_t prev_ball_cap, prev_flat_cap, flat_cap;
    uint32_t prev_ball_count, prev_count;
    uint32_t *prev_id, *prev_first, *prev_n, *prev_sorted, *cur_sorted, *cur_ids;
    size_t prev_group_cap, prev_sorted_cap, cur_sorted_cap, cur_ids_cap;
    surf_table grid;
    uint32_t grid_gen;
    uint32_t *grid_next;
    size_t grid_next_cap;
    float grid_inv;
    uint8_t *taken;
    size_t taken_cap;
    lava_metaball_group *mix_groups;
    float *mix_weights;
    size_t *mix_at;
    size_t mix_cap, mix_at_cap, mix_ball_cap, mix_ball_count;
    uint32_t mix_count;
    lava_ball *mix_balls;
    uint32_t *mix_partner; /* per mix group: a bridge's big blob_id, else UINT32_MAX */
    size_t mix_partner_cap;

    /* Cube tables built once at create: the edges (lowest corner, direction bit), and each
       face's corners and edges in order counter-clockwise seen from outside the cube, with
       the face's two axes (its corners' order in lattice terms, the same from either cell). */
    uint8_t edge_a[SURF_EDGES], edge_dir[SURF_EDGES];
    uint8_t face_corner[6][4], face_edge[6][4];
    uint8_t edge_faces[SURF_EDGES]; /* bit f set when the edge lies on face f */
};

/* ---- Across the files ----------------------------------------------------------------------- */

/* Fills the cube tables of a new extractor (surface_tables.c). */
void lava_surface_cube_tables(lava_surface *s);

/* Empties the brick table and the bricks for a new group (surface_field.c). */
void lava_surface_new_generation(lava_surface *s);

/* Loads a group's usable balls into the bucket grid: their count, or -1 when out of memory
   (surface_field.c). */
int64_t lava_surface_load_group(lava_surface *s, const lava_metaball_group *g, double y_lo,
                                double y_hi, float *centroid, uint32_t *bad);

/* The brick holding lattice corner (i, j, k), filled on first use; NULL when out of memory or
   over the brick cap, then s->stop is set (surface_field.c). */
surf_brick *lava_surface_brick_at(lava_surface *s, int i, int j, int k);

/* The enclosed volume (cm^3) of the group's triangles from index i0 on, and its slope with
   the level, -sum(area / |gradient|) (surface_volume.c). */
double lava_surface_group_volume(const lava_surface *s, uint32_t i0, double *slope);

/* The level blob `id` was drawn at in the last call, or 0 when it was not (surface_volume.c). */
float lava_surface_level_recall(const lava_surface *s, uint32_t id);

/* Keeps blob `id`'s level for the next call; -1 when out of memory (surface_volume.c). */
int lava_surface_level_keep(lava_surface *s, uint32_t id, float level);

/* Makes the levels kept in this call the ones the next call recalls (surface_volume.c). */
void lava_surface_level_turn(lava_surface *s);

/* Room for n balls in the group's arrays; -1 when out of memory (surface_field.c). */
int lava_surface_reserve_balls(lava_surface *s, uint32_t n);

/* Loads n stored nodes (centres within lo..hi, support rmax, weights w, seed directions) as
   the group's balls; -1 when out of memory (surface_field.c). */
int lava_surface_load_nodes(lava_surface *s, const lava_ball *nodes, const float *w,
                            const int8_t *seed, uint32_t n, const float lo[3],
                            const float hi[3], float rmax);

/* Moves the contact term of every filled brick to the current level (surface_field.c). */
void lava_surface_contact_relevel(lava_surface *s);

/* The loaded group's field at p, by the bucket grid (surface_field.c). */
float lava_surface_field_at(const lava_surface *s, const float p[3]);

/* Walks from ball bi's centre to the surface and floods it from there (surface_march.c). */
void lava_surface_seed(lava_surface *s, uint32_t bi, float extent);

/* Moves the group's new vertices half their facets' mean sag along their normals
   (surface_march.c). */
void lava_surface_settle(lava_surface *s, uint32_t v0, uint32_t i0);

/* Composes this call's groups with the merges and splits under way into s->mix_groups;
   0, or -1 when out of memory (surface_blend.c). */
int lava_surface_blend(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                       const float *weights, double now, double span);

/* Remembers this call's groups for the next call's blending (surface_blend.c). */
int lava_surface_blend_remember(lava_surface *s, const lava_metaball_group *groups,
                                uint32_t count, double now);

/* Ends fade i (surface_blend.c). */
void lava_surface_fade_drop(lava_surface *s, uint32_t i);

/* ---- Small helpers ------------------------------------------------------------------------- */

/* Dot product of two 3-vectors. */
static inline float surf_dot(const float a[3], const float b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* Whether a ball is usable: finite and inside the LAVA_SURFACE_MAX_* limits. */
static inline int surf_ball_ok(const lava_ball *b)
{
    if (!isfinite(b->x) || !isfinite(b->y) || !isfinite(b->z) || !isfinite(b->radius))
        return 0;
    if (b->radius < LAVA_SURFACE_MIN_RADIUS || b->radius > LAVA_SURFACE_MAX_RADIUS)
        return 0;
    return fabsf(b->x) <= LAVA_SURFACE_MAX_COORD && fabsf(b->y) <= LAVA_SURFACE_MAX_COORD &&
           fabsf(b->z) <= LAVA_SURFACE_MAX_COORD;
}

/* A ball's temperature clamped to [0, 1] (NaN gives 0). */
static inline float surf_temperature(float t)
{
    if (!(t >= 0.0f))
        return 0.0f; /* also NaN */
    return t > 1.0f ? 1.0f : t;
}

/* Grows *p (capacity *cap elements of elem bytes) by doubling to hold need; -1 when out of
   memory (then *p is unchanged). */
static inline int surf_grow(void **p, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap)
        return 0;
    size_t n = *cap ? *cap : 256;
    while (n < need)
        n *= 2;
    void *q = realloc(*p, n * elem);
    if (!q)
        return -1;
    *p = q;
    *cap = n;
    return 0;
}

/* Marks the call out of memory and stops it. */
static inline void surf_fail_oom(lava_surface *s)
{
    s->rep.flags |= LAVA_SURFACE_OUT_OF_MEMORY;
    s->stop = 1;
}

/* Index of lattice corner (i, j, k) inside its brick. */
static inline uint32_t surf_local(int i, int j, int k)
{
    return ((uint32_t)(k + LATTICE_HALF) & SURF_BRICK_MASK) << (2 * SURF_BRICK_BITS) |
           ((uint32_t)(j + LATTICE_HALF) & SURF_BRICK_MASK) << SURF_BRICK_BITS |
           ((uint32_t)(i + LATTICE_HALF) & SURF_BRICK_MASK);
}

/* Field sum at one lattice corner; 0 when out of memory (then s->stop is set). */
static inline float surf_corner(lava_surface *s, int i, int j, int k)
{
    surf_brick *b = lava_surface_brick_at(s, i, j, k);
    return b ? *surf_val(b, SURF_F, surf_local(i, j, k)) : 0.0f;
}

#endif
