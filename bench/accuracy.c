/* Accuracy against ultra: long runs that compare distributions (wax heights, blob rise and fall
   speeds, blob counts), the invariants, the enclosed volume and how the drawn wax looks
   (each blob's volume, smoothness, aspect, contact), and the short-horizon trajectory error
   for halving step sizes. The runs are independent processes (fork), up to
   `jobs` at a time, the dearest first, writing into shared memory, because they are the bulk
   of the benchmark's time; the caller polls the pool between its own measurements. */
#include "bench.h"
#include "stats.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "geometry.h"
#include "shape.h"
#include "stepper.h"
#include "surface.h"

#define SPEED_MAX 20.0              /* cm/s; faster blobs land in the last bin */
#define VOLUME_EVERY 20             /* samples between measurements of the drawn wax */
#define LOOK_MIN_TRIANGLES 50       /* smaller pieces are too faceted for a shape */
#define POOL_REACH 2.0              /* cm: a piece reaching this near the bottle's bottom is
                                       the pool (or lies in it), not a free blob */
#define GLASS_REACH 0.05            /* cm: a vertex this near the glass is pressed on it */
#define CONTACT_MAX_SAMPLES 2048    /* per run and pooled: 4 runs of 600 s take 408 */
#define CONV_MAX_POINTS 65536       /* diagnostic points kept per convergence run */
#define CONV_HORIZON 1.0            /* simulated seconds from the shared initial state */
#define STEPS_PER_FRAME 4           /* 1/30 s: the program's frames, surfaced when timed */

/* Long runs per backend: a slot per level and seed (BENCH_SEED + k), then the knob series.
   Which slots run is level_runs': every level below ultra at BENCH_DEFAULT_SEEDS seeds, ultra
   at BENCH_ULTRA_SEEDS. A level is judged by its runs pooled against ultra's pooled: the cheap
   levels' extra seeds cost little and leave ultra's runs as most of the comparison's variance.
   The noise floor is one run of the default (BENCH_SEED + 1) against another (BENCH_SEED). */
enum {
    LONG_SERIES_FIRST = LAVA_QUALITY_COUNT * BENCH_DEFAULT_SEEDS,
    LONG_PER_BACKEND = LONG_SERIES_FIRST + BENCH_SERIES_MAX
};

typedef struct longrun_job {
    int backend, level;
    uint64_t seed;
    char knob[32];             /* a series run: the default level with knob = knob_value */
    double knob_value, knob_base;   /* ... and the knob's value at the default level */
    int ok;
    bench_hist height, rise, fall;
    double blob_sum, samples, volume_sum, volume_samples;
    bench_block block[BENCH_INTERVAL_BLOCKS];
    int blocks;
    /* The drawn wax's looks: the worst blob volume (once volume_blob_samples > 0), the free
       blobs' smoothness and aspect (rising, falling) as weighted sums, and each sample's
       deepest contact. */
    double volume_worst, volume_blob_samples;
    double smooth_sum, smooth_weight, aspect_sum[2], aspect_weight[2];
    double pool_over_half;     /* samples whose pool holds over half the wax */
    double pool_lifted;        /* samples with most of the wax in one blob off the bottom */
    double bulb_bare;          /* samples with no wax over the bulb */
    uint32_t contacts;
    float contact[CONTACT_MAX_SAMPLES];
    uint64_t outside, non_finite;
    double cpu_s, long_run;    /* the child's CPU seconds (all of it), simulated seconds */
    int timed;                 /* the level's BENCH_SEED run: it times the level's cost too */
    bench_level_timing timing;
} longrun_job;

typedef struct conv_job {
    int backend, index;        /* index < halvings: tested; == halvings: the reference */
    double knob_value, step;
    char knob[32];
    int ok;
    uint32_t points;
    float pos[3 * CONV_MAX_POINTS];
} conv_job;

/* ---- Long runs ------------------------------------------------------------------------------ */

typedef struct blob_sample {
    uint32_t id;
    double y, mass;
    double x, z;    /* the rest of its centroid, to find its surface */
    double low;     /* its lowest ball centre or vertex, cm */
    double vy;      /* cm/s since the last sample; NAN: not followed (or the pool) */
} blob_sample;

static int by_id(const void *a, const void *b)
{
    uint32_t x = ((const blob_sample *)a)->id, y = ((const blob_sample *)b)->id;
    return x < y ? -1 : x > y;
}

/* The frame's blobs (centroid height and share of the wax) and its wax heights. */
/* The bulb's patch of the bottom: within this share of the glass's bottom radius of the axis,
   and POOL_REACH of the bottom. Wax there covers the bulb. */
#define BULB_PATCH 0.3
/* A blob holding this share of the wax clear of the bottom, over a bare bulb, is the pool
   lifted whole. */
#define LIFTED_SHARE 0.7

/* The frame's blobs into out (the metaball groups', then the meshes'), and into *covered
   whether any wax lies over the bulb's patch (patch2: its radius squared). */
static uint32_t frame_blobs(const lava_frame *f, blob_sample *out, uint32_t max, bench_hist *height,
                            double patch2, int *covered)
{
    uint32_t n = 0;
    *covered = 0;
    double balls = 0;
    for (uint32_t g = 0; g < f->group_count; g++)
        balls += f->groups[g].ball_count;
    for (uint32_t g = 0; g < f->group_count && n < max; g++) {
        const lava_metaball_group *gr = &f->groups[g];
        if (!gr->ball_count)
            continue;
        double sx = 0, sy = 0, sz = 0, low = INFINITY;
        for (uint32_t i = 0; i < gr->ball_count; i++) {
            low = fmin(low, gr->balls[i].y);
            const lava_ball *ba = &gr->balls[i];
            *covered |= ba->y < POOL_REACH && ba->x * ba->x + ba->z * ba->z < patch2;
            sx += gr->balls[i].x;
            sy += gr->balls[i].y;
            sz += gr->balls[i].z;
            bench_hist_add(height, gr->balls[i].y, 1.0 / balls);
        }
        out[n++] = (blob_sample){gr->blob_id, sy / gr->ball_count, gr->ball_count / balls,
                                 sx / gr->ball_count, sz / gr->ball_count, low, NAN};
    }
    double total = 0;
    for (uint32_t m = 0; m < f->mesh_count; m++)
        total += fabs(bench_geometry_volume(f->meshes[m].vertices, f->meshes[m].indices,
                                            f->meshes[m].index_count, NULL));
    for (uint32_t m = 0; m < f->mesh_count && n < max && total > 0; m++) {
        const lava_mesh *me = &f->meshes[m];
        double c[3];
        double v = fabs(bench_geometry_volume(me->vertices, me->indices, me->index_count, c));
        if (!me->vertex_count || !(v > 0))
            continue;
        /* Each vertex stands for an equal share of its blob's volume. */
        double low = INFINITY;
        for (uint32_t i = 0; i < me->vertex_count; i++) {
            const float *p = me->vertices[i].position;
            low = fmin(low, p[1]);
            *covered |= p[1] < POOL_REACH && p[0] * p[0] + p[2] * p[2] < patch2;
            bench_hist_add(height, me->vertices[i].position[1], v / total / me->vertex_count);
        }
        out[n++] = (blob_sample){me->blob_id, c[1], v / total, c[0], c[2], low, NAN};
    }
    return n;
}

/* The wax the program draws for s->frame, made by surf (not the session's own extractor, whose
   blending follows the timed frames) into g: the backend's meshes, then the surface. */
static void sample_wax(lava_surface *surf, const lava_session *s, lava_geometry *g,
                       lava_surface_report *report)
{
    lava_demand d;
    bench_view_demand(s, LAVA_WANT_SURFACE, &d);
    lava_surface_options so;
    /* Samples are seconds apart: each stands alone (a blend would only ever show its first
       frame, and its bridges overlap the blobs they join). */
    lava_session_wax_into(s, surf, &d, 1.0, 0, g, &so, report);
}

/* The volume of that wax, g and report as sample_wax left them. */
static double surface_volume(const lava_session *s, const lava_geometry *g,
                             const lava_surface_report *report)
{
    const lava_frame *f = &s->frame;
    if (f->mesh_count) {
        double v = 0;
        for (uint32_t m = 0; m < f->mesh_count; m++)
            v += bench_geometry_volume(f->meshes[m].vertices, f->meshes[m].indices,
                                       f->meshes[m].index_count, NULL);
        return v;
    }
    if (report->flags & LAVA_SURFACE_OUT_OF_MEMORY)
        return NAN;
    /* Wax drawn true to its volume: the blobs' own surfaces against their wax, scaled to the
       lamp's (the bridges that grow a merging pair's neck overlap the two and are left out). */
    if (report->volume_wax > 0)
        return report->volume_enclosed / report->volume_wax * s->lamp.wax_volume;
    return bench_geometry_volume(g->vertices, g->indices, g->index_count, NULL);
}

/* One long run's working state from sample to sample. */
typedef struct longrun_state {
    lava_session s;
    longrun_job *j;
    blob_sample *prev, *cur;   /* the last sample's blobs and this one's, by id */
    uint32_t n_prev;
    /* The volume's surface apart from the timed frames' (the session's own): a surface keeps
       state between builds, so each sees its own sequence of frames. */
    lava_surface *surf;
    lava_geometry geo;
    /* The drawn wax's pieces: a label per triangle, union-find scratch, each piece's box and
       triangle count. */
    uint32_t *triangle_piece, *vertex_scratch, *piece_triangles;
    float (*piece_box)[6];
    size_t triangle_piece_cap, vertex_scratch_cap, piece_triangles_cap, piece_box_cap;
    lava_demand demand;        /* the samples' fills */
    bench_view view;           /* the timed frames' view, as a window keeps it */
    int frame_steps;           /* physics steps since the last timed frame */
    bench_hist *block_start;         /* height, rise, fall as the current block found them */
    double block_blobs, block_samples;
} longrun_state;

enum { LONGRUN_MAX_BLOBS = 1 << 16 };

/* Opens the run's scene and what its samples need; 0, or -1 (nothing left open). */
static int longrun_open(const char *name, longrun_job *j, longrun_state *r)
{
    char err[8192];
    const bench_set knob = {j->knob, j->knob_value};
    if (bench_scene_open(&r->s, name, (lava_quality)j->level, &knob, j->knob[0] ? 1 : 0,
                         j->seed, err, sizeof err) != 0) {
        bench_progress("%s %s: %s", name, lava_cli_quality_name((lava_quality)j->level), err);
        return -1;
    }
    r->j = j;
    bench_hist_init(&j->height, 0, r->s.theme.bottle.height, BENCH_HEIGHT_BINS);
    bench_hist_init(&j->rise, 0, SPEED_MAX, BENCH_SPEED_BINS);
    bench_hist_init(&j->fall, 0, SPEED_MAX, BENCH_SPEED_BINS);
    r->prev = malloc(LONGRUN_MAX_BLOBS * sizeof *r->prev);
    r->cur = malloc(LONGRUN_MAX_BLOBS * sizeof *r->cur);
    r->surf = lava_surface_create();
    r->block_start = calloc(3, sizeof *r->block_start);
    r->block_blobs = r->block_samples = 0;
    j->blocks = 0;
    r->geo = (lava_geometry){0};
    r->triangle_piece = r->vertex_scratch = r->piece_triangles = NULL;
    r->piece_box = NULL;
    r->triangle_piece_cap = r->vertex_scratch_cap = r->piece_triangles_cap = r->piece_box_cap =
        0;
    if (!r->prev || !r->cur || !r->surf || !r->block_start) {
        free(r->prev);
        free(r->cur);
        free(r->block_start);
        lava_surface_destroy(r->surf);
        bench_scene_close(&r->s);
        return -1;
    }
    r->n_prev = 0;
    bench_view_demand(&r->s, LAVA_WANT_SURFACE, &r->demand);
    bench_view_init(&r->s, &r->view);
    r->frame_steps = 0;
    return 0;
}

static void longrun_close(longrun_state *r)
{
    free(r->triangle_piece);
    free(r->vertex_scratch);
    free(r->piece_triangles);
    free(r->piece_box);
    lava_geometry_free(&r->geo);
    lava_surface_destroy(r->surf);
    free(r->prev);
    free(r->cur);
    free(r->block_start);
    bench_scene_close(&r->s);
}

/* What the samples since the last block's end added, as the next block. */
static void block_take(float *out, bench_hist *start, const bench_hist *now)
{
    for (int i = 0; i < now->bins; i++)
        out[i] = (float)(now->w[i] - start->w[i]);
    *start = *now;
}

/* After counted sample `index` of `counted`: closes its block if it is the block's last. The
   samples fall in BENCH_INTERVAL_BLOCKS blocks of equal length (fewer in a run too short for
   them). */
static void longrun_block_end(longrun_state *r, long index, long counted)
{
    longrun_job *j = r->j;
    long blocks = counted < BENCH_INTERVAL_BLOCKS ? counted : BENCH_INTERVAL_BLOCKS;
    if (index + 1 < counted && (index + 1) * blocks / counted == index * blocks / counted)
        return;
    if (j->blocks >= BENCH_INTERVAL_BLOCKS)
        return;
    bench_block *b = &j->block[j->blocks++];
    block_take(b->height, &r->block_start[0], &j->height);
    block_take(b->rise, &r->block_start[1], &j->rise);
    block_take(b->fall, &r->block_start[2], &j->fall);
    b->blob_sum = j->blob_sum - r->block_blobs;
    b->samples = j->samples - r->block_samples;
    r->block_blobs = j->blob_sum;
    r->block_samples = j->samples;
}

/* One sample's physics as timed frames: a frame every 1/30 s, made as the program makes them
   (a surface that keeps state from frame to frame costs what it costs there): fill, then the
   wax. */
static void longrun_timed_frames(const bench_config *c, longrun_state *r,
                                 bench_level_timing *timing)
{
    long steps = lround(c->sample_every / LAVA_PHYSICS_STEP);
    for (long i = 0; i < steps; i++) {
        lava_session_step(&r->s, LAVA_PHYSICS_STEP);
        if (++r->frame_steps < STEPS_PER_FRAME)
            continue;
        r->frame_steps = 0;
        double fill_cpu = bench_cpu_now();
        bench_scene_frame(&r->s, &r->view);
        timing->surface_cpu_s += bench_cpu_now() - fill_cpu;
        timing->triangles += r->s.wax.index_count / 3.0;
        timing->surface_frames++;
    }
}

/* The blobs' rise and fall speeds since the last sample (from the second counted sample on:
   speeds), weighted by their share of the wax; the frame's blobs become the last sample's.
   Returns how many blobs the frame has. */
static uint32_t longrun_speeds(const bench_config *c, longrun_state *r, const lava_frame *f,
                               int speeds)
{
    longrun_job *j = r->j;
    blob_sample *cur = r->cur;
    double patch = BULB_PATCH * lava_bottle_radius(&r->s.theme.bottle, 0.0);
    int covered;
    uint32_t n = frame_blobs(f, cur, LONGRUN_MAX_BLOBS, &j->height, patch * patch, &covered);
    /* The pool (the largest blob) is not a rising or falling blob. */
    uint32_t pool = 0;
    for (uint32_t i = 1; i < n; i++)
        if (cur[i].mass > cur[pool].mass)
            pool = i;
    /* It covers the bulb as one mass when it lies on the bottom and holds most of the wax
       (lumps side by side on the bottom are blobs of their own, and none holds half). */
    if (n && cur[pool].low < POOL_REACH && cur[pool].mass > 0.5)
        j->pool_over_half++;
    /* The pool lifted whole: most of the wax one blob off the bottom, the bulb bare (a tall
       column rooted in the pool reaches the bottom, and is not counted). */
    if (!covered)
        j->bulb_bare++;
    if (n && !covered && cur[pool].low >= POOL_REACH && cur[pool].mass > LIFTED_SHARE)
        j->pool_lifted++;
    if (n)
        cur[pool].id = UINT32_MAX;
    qsort(cur, n, sizeof *cur, by_id);
    for (uint32_t i = 0; i < n && speeds; i++) {
        if (cur[i].id == UINT32_MAX)
            continue;
        blob_sample *p = bsearch(&cur[i], r->prev, r->n_prev, sizeof *r->prev, by_id);
        if (!p)
            continue;
        double v = (cur[i].y - p->y) / c->sample_every;
        cur[i].vy = v;
        bench_hist_add(v >= 0 ? &j->rise : &j->fall, fabs(v), cur[i].mass);
    }
    memcpy(r->prev, cur, n * sizeof *cur);
    r->n_prev = n;
    return n;
}

/* p grown to hold n entries of `size` bytes (*cap of them so far), or NULL when out of memory
   (p is then still its owner's to free). */
static void *grown(void *p, size_t *cap, size_t n, size_t size)
{
    if (n <= *cap)
        return p;
    void *q = realloc(p, n * size);
    if (q)
        *cap = n;
    return q;
}

/* The look's buffers for a wax of `triangles` and `vertices`; 0, or -1 when out of memory. */
static int look_buffers(longrun_state *r, size_t triangles, size_t vertices)
{
    void *p = grown(r->triangle_piece, &r->triangle_piece_cap, triangles + 1,
                    sizeof *r->triangle_piece);
    if (!p)
        return -1;
    r->triangle_piece = p;
    if (!(p = grown(r->vertex_scratch, &r->vertex_scratch_cap, 2 * vertices + 1,
                    sizeof *r->vertex_scratch)))
        return -1;
    r->vertex_scratch = p;
    return 0;
}

/* The per-piece buffers for `pieces`; 0 or -1. */
static int piece_buffers(longrun_state *r, size_t pieces)
{
    void *p = grown(r->piece_triangles, &r->piece_triangles_cap, pieces + 1,
                    sizeof *r->piece_triangles);
    if (!p)
        return -1;
    r->piece_triangles = p;
    if (!(p = grown(r->piece_box, &r->piece_box_cap, pieces + 1, sizeof *r->piece_box)))
        return -1;
    r->piece_box = p;
    return 0;
}

/* The last sample's blob whose centroid is nearest c and within `reach` of it, or NULL: the
   blob a surface piece was drawn from. */
static const blob_sample *blob_near(const longrun_state *r, const double c[3], double reach)
{
    const blob_sample *best = NULL;
    double best_d2 = reach * reach;
    for (uint32_t i = 0; i < r->n_prev; i++) {
        const blob_sample *b = &r->prev[i];
        double dx = b->x - c[0], dy = b->y - c[1], dz = b->z - c[2];
        double d2 = dx * dx + dy * dy + dz * dz;
        if (d2 <= best_d2) {
            best_d2 = d2;
            best = b;
        }
    }
    return best;
}

/* Does any vertex of the piece lie on the glass (within GLASS_REACH), where the program
   presses the wax flat? */
static int piece_on_glass(const longrun_state *r, uint32_t piece, uint32_t index_count)
{
    const lava_geometry *g = &r->geo;
    const lava_bottle *bottle = &r->s.theme.bottle;
    for (uint32_t t = 0; t + 2 < index_count; t += 3) {
        if (r->triangle_piece[t / 3] != piece)
            continue;
        for (int c = 0; c < 3; c++) {
            const float *v = g->vertices[g->indices[t + c]].position;
            if (lava_bottle_radius(bottle, v[1]) - hypot(v[0], v[2]) < GLASS_REACH)
                return 1;
        }
    }
    return 0;
}

/* One free piece's smoothness (unless it lies on the glass: flattened there, it is no
   ellipsoid, and no rougher) and aspect into the run's sums, by its moment ellipsoid. */
static void look_piece(longrun_state *r, uint32_t piece, uint32_t index_count)
{
    longrun_job *j = r->j;
    const lava_geometry *g = &r->geo;
    lava_shape sh;
    if (lava_shape_measure(g->vertices, g->indices, index_count, r->triangle_piece, piece,
                           &sh) != 0)
        return;
    if (!(sh.mean_radius > 0.0) || !(sh.width > 0.0))
        return;
    if (!piece_on_glass(r, piece, index_count)) {
        j->smooth_sum += sh.volume * sh.rms / sh.mean_radius;
        j->smooth_weight += sh.volume;
    }
    /* Rising or falling by the speed of the blob it was drawn from. */
    const blob_sample *b = blob_near(r, sh.centre, sh.mean_radius);
    if (!b || !isfinite(b->vy))
        return;
    int falling = b->vy < 0;
    j->aspect_sum[falling] += sh.volume * sh.height / sh.width;
    j->aspect_weight[falling] += sh.volume;
}

/* The backend's meshes into r->geo, each triangle labelled with its mesh (a mesh need not
   share its vertices at a crease: the mesh backend's pool has its own for its top, side and
   bottom, so connectivity would cut it in three); the number of meshes, or -1 when out of
   memory. */
static int64_t mesh_pieces(longrun_state *r, const lava_frame *f)
{
    lava_geometry *g = &r->geo;
    lava_geometry_clear(g);
    uint64_t vertices = 0, indices = 0;
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        vertices += f->meshes[m].vertex_count;
        indices += f->meshes[m].index_count;
    }
    if (vertices > UINT32_MAX || indices > UINT32_MAX ||
        lava_geometry_reserve(g, (uint32_t)vertices, (uint32_t)indices) != 0 ||
        look_buffers(r, indices / 3, 0) != 0)
        return -1;
    uint32_t pieces = 0;
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        const lava_mesh *me = &f->meshes[m];
        uint32_t base = g->vertex_count, triangles = g->index_count / 3;
        for (uint32_t i = 0; i < me->vertex_count; i++)
            lava_geometry_push_vertex(g, me->vertices[i].position, me->vertices[i].normal,
                                      me->vertices[i].temperature);
        for (uint32_t t = 0; t + 2 < me->index_count; t += 3) {
            const uint32_t *c = &me->indices[t];
            if (c[0] < me->vertex_count && c[1] < me->vertex_count && c[2] < me->vertex_count)
                lava_geometry_push_triangle(g, base + c[0], base + c[1], base + c[2]);
        }
        for (uint32_t t = triangles; t < g->index_count / 3; t++)
            r->triangle_piece[t] = pieces;
        pieces += g->index_count / 3 > triangles;
    }
    return pieces;
}

/* How the wax looks at a volume sample: the worst blob volume of the surface's report, each
   free piece's smoothness and aspect, and the deepest contact between two pieces. The pieces
   are the backend's meshes, or the connected meshes of the surface sample_wax drew into
   r->geo, blending bridges left out (they overlap the blobs they join by design). */
static void longrun_look(longrun_state *r, const lava_frame *f,
                         const lava_surface_report *report)
{
    longrun_job *j = r->j;
    const lava_geometry *g = &r->geo;
    if (report->groups_volume_true > 0) {
        j->volume_worst = j->volume_blob_samples > 0
                              ? fmax(j->volume_worst, report->volume_error_max)
                              : report->volume_error_max;
        j->volume_blob_samples++;
    }
    uint32_t index_count, pieces;
    if (f->mesh_count) {
        int64_t n = mesh_pieces(r, f);
        if (n < 0)
            return;
        pieces = (uint32_t)n;
        index_count = g->index_count;
    } else {
        uint32_t bridges = 3 * report->bridge_triangles;
        index_count = g->index_count > bridges ? g->index_count - bridges : 0;
        if (look_buffers(r, index_count / 3, g->vertex_count) != 0)
            return;
        pieces = lava_shape_pieces(g->indices, index_count, g->vertex_count, r->triangle_piece,
                                   r->vertex_scratch);
    }
    uint32_t triangles = index_count / 3;
    if (piece_buffers(r, pieces) != 0)
        return;
    for (uint32_t p = 0; p < pieces; p++) {
        r->piece_triangles[p] = 0;
        for (int k = 0; k < 3; k++) {
            r->piece_box[p][k] = INFINITY;
            r->piece_box[p][3 + k] = -INFINITY;
        }
    }
    for (uint32_t t = 0; t < triangles; t++) {
        uint32_t p = r->triangle_piece[t];
        r->piece_triangles[p]++;
        for (int c = 0; c < 3; c++)
            for (int k = 0; k < 3; k++) {
                float x = g->vertices[g->indices[3 * t + c]].position[k];
                r->piece_box[p][k] = fminf(r->piece_box[p][k], x);
                r->piece_box[p][3 + k] = fmaxf(r->piece_box[p][3 + k], x);
            }
    }
    for (uint32_t p = 0; p < pieces; p++)
        if (r->piece_triangles[p] >= LOOK_MIN_TRIANGLES && r->piece_box[p][1] >= POOL_REACH)
            look_piece(r, p, index_count);
    /* Only pieces whose boxes overlap can press into each other. */
    double deepest = 0.0;
    for (uint32_t a = 0; a < pieces; a++)
        for (uint32_t b = a + 1; b < pieces; b++) {
            int apart = 0;
            for (int k = 0; k < 3; k++)
                apart |= r->piece_box[a][k] > r->piece_box[b][3 + k] ||
                         r->piece_box[b][k] > r->piece_box[a][3 + k];
            if (apart)
                continue;
            double d = lava_shape_contact_depth(g->vertices, g->indices, index_count,
                                                r->triangle_piece, a, b);
            if (isfinite(d))
                deepest = fmax(deepest, d);
        }
    if (j->contacts < CONTACT_MAX_SAMPLES)
        j->contact[j->contacts++] = (float)deepest;
}

/* A counted sample's statistics: speeds, blob count, invariants and, every VOLUME_EVERY
   samples (index: the sample's count from the first counted one), the enclosed volume and
   the drawn wax's looks. */
static void longrun_sample(const bench_config *c, longrun_state *r, long index)
{
    longrun_job *j = r->j;
    lava_session_fill_frame(&r->s, &r->demand);
    const lava_frame f = r->s.frame;
    uint32_t n = longrun_speeds(c, r, &f, index > 0);

    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    if (r->s.plugin.backend.get_stats)
        r->s.plugin.backend.get_stats(r->s.sim, &st);
    j->blob_sum += r->s.plugin.backend.get_stats ? st.blob_count : n;
    j->samples++;
    if (st.outside_glass > j->outside)
        j->outside = st.outside_glass;
    if (st.non_finite > j->non_finite)
        j->non_finite = st.non_finite;
    if (index % VOLUME_EVERY != 0)
        return;
    lava_surface_report report;
    memset(&report, 0, sizeof report);
    if (!f.mesh_count)
        sample_wax(r->surf, &r->s, &r->geo, &report);
    double v = surface_volume(&r->s, &r->geo, &report);
    if (isfinite(v) && r->s.lamp.wax_volume > 0) {
        j->volume_sum += v / r->s.lamp.wax_volume;
        j->volume_samples++;
    }
    if (!(report.flags & LAVA_SURFACE_OUT_OF_MEMORY))
        longrun_look(r, &f, &report);
}

/* One long run: its statistics, and the level's timing if j->timed. timing_only: no
   statistics, the counted samples start once the physics is timed, and the run stops when the
   surface is (bench_time_level). */
static void run_longrun(const bench_config *c, const char *name, longrun_job *j, double weight,
                        int timing_only)
{
    longrun_state r;
    if (longrun_open(name, j, &r) != 0)
        return;
    long samples = lround(c->long_run / c->sample_every), skip = lround(c->long_skip /
                                                                           c->sample_every);
    /* The samples whose steps time the physics, (timed_from, timed_to], and the first whose
       frames time the surface: a counted one (the lamp at work), after the physics. */
    long timed_from = lround(c->warmup / c->sample_every),
         timed_to = lround((c->warmup + c->physics_time) / c->sample_every);
    if (timing_only)
        skip = timed_to + 1;
    long surface_from = skip > timed_to ? skip : timed_to + 1;
    bench_level_timing *timing = j->timed ? &j->timing : NULL;
    /* A run planned to take minutes says how far it is, four times. */
    long quarter = weight > 120 ? samples / 4 : 0;
    double t0 = bench_cpu_now();
    for (long k = 1; k <= samples; k++) {
        int time_physics = timing && k > timed_from && k <= timed_to;
        int time_surface = timing && k >= surface_from &&
                           (timing->surface_frames < c->surface_frames ||
                            (!timing_only && timing->surface_cpu_s < BENCH_SURFACE_CPU_MIN));
        if (timing_only && timing && k > surface_from && !time_surface)
            break;
        double step_cpu = time_physics ? bench_cpu_now() : 0;
        if (time_surface)
            longrun_timed_frames(c, &r, timing);
        else
            bench_scene_run(&r.s, c->sample_every);
        if (time_physics) {
            timing->physics_cpu_s += bench_cpu_now() - step_cpu;
            timing->physics_sim_s += c->sample_every;
        }
        if (quarter > 0 && k % quarter == 0 && k < samples)
            bench_progress("  %s %s: %.0f of %.0f simulated s, %.0f s CPU", name,
                           lava_cli_quality_name((lava_quality)j->level), k * c->sample_every,
                           c->long_run, bench_cpu_now() - t0);
        if (k < skip)
            continue;
        if (timing_only) {
            bench_poll();
        } else {
            longrun_sample(c, &r, k - skip);
            longrun_block_end(&r, k - skip, samples - skip + 1);
        }
    }
    j->ok = 1;
    j->long_run = c->long_run;
    if (timing)
        timing->done = timing->physics_sim_s > 0 && timing->surface_frames > 0;
    longrun_close(&r);
}

int bench_time_level(const bench_config *c, const char *backend, lava_quality q,
                     bench_level_timing *t)
{
    static longrun_job j;   /* large (three histograms) */
    memset(&j, 0, sizeof j);
    j.level = (int)q;
    j.seed = BENCH_SEED;
    j.timed = 1;
    run_longrun(c, backend, &j, 0, 1);
    *t = j.timing;
    return j.ok ? 0 : -1;
}

/* ---- Convergence ---------------------------------------------------------------------------- */

/* The parameter that forces a backend's step size, by its role: least substeps per 1/120 s
   (step = 1/120 s / value), or a step rate (step = 1 s / value). Writes its key into knob
   (the scene's descriptor goes when the scene closes), base: its value in the scene (opened
   at the default level), and *substeps whether it counts substeps; 0, or -1 if it has none. */
static int step_knob(const lava_session *s, char knob[32], double *base, int *substeps)
{
    int k = lava_params_role_index(s->backend, LAVA_ROLE_SUBSTEPS);
    *substeps = k >= 0;
    if (k < 0)
        k = lava_params_role_index(s->backend, LAVA_ROLE_STEP_RATE);
    if (k < 0)
        return -1;
    snprintf(knob, 32, "%s", s->backend->params[k].key);
    *base = s->values.backend[k];
    return 0;
}

static void run_conv(const bench_config *c, const char *name, conv_job *j)
{
    lava_session s;
    char err[8192];
    if (bench_scene_open(&s, name, LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0, BENCH_SEED, err,
                         sizeof err) != 0)
        return;
    double base;
    char knob[32];
    int substeps;
    int found = step_knob(&s, knob, &base, &substeps) == 0;
    /* Every run shares the warm-up, at the default step; only the last second differs. */
    bench_scene_run(&s, bench_conv_warmup(c));
    if (!found || bench_scene_set(&s, knob, j->knob_value) != 0) {
        bench_scene_close(&s);
        return;
    }
    bench_scene_run(&s, CONV_HORIZON);
    lava_demand d;
    bench_view_demand(&s, LAVA_WANT_DIAGNOSTICS, &d);
    lava_frame f;
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    s.plugin.backend.fill_frame(s.sim, &d, &f);
    j->points = f.point_count < CONV_MAX_POINTS ? f.point_count : CONV_MAX_POINTS;
    for (uint32_t i = 0; i < j->points; i++)
        memcpy(&j->pos[3 * i], f.points[i].position, sizeof f.points[i].position);
    snprintf(j->knob, sizeof j->knob, "%s", knob);
    j->ok = 1;
    bench_scene_close(&s);
}

/* RMS distance from each point of a to the nearest point of b. Nearest, not same index: a
   backend may reorder its arrays (the particles backend sorts them by cell), and while the
   error is well under the spacing the nearest point is the same particle. */
static double nearest_rms(const conv_job *a, const conv_job *b)
{
    if (!a->points || !b->points)
        return NAN;
    double sum = 0;
    for (uint32_t i = 0; i < a->points; i++) {
        const float *p = &a->pos[3 * i];
        double best = INFINITY;
        for (uint32_t k = 0; k < b->points; k++) {
            const float *q = &b->pos[3 * k];
            double dx = (double)p[0] - q[0], dy = (double)p[1] - q[1], dz = (double)p[2] - q[2];
            double d = dx * dx + dy * dy + dz * dz;
            if (d < best)
                best = d;
        }
        sum += best;
    }
    return sqrt(sum / a->points);
}

/* ---- The worker pool ------------------------------------------------------------------------ */

typedef struct task {
    int kind;            /* 0 long run, 1 convergence */
    int index;
    double weight;       /* expected CPU seconds, to start the longest first */
    char label[96];
} task;

struct bench_pool {
    const bench_config *c;
    char (*names)[64];
    int backends;
    const int *selected;
    longrun_job *lj;
    conv_job *cj;
    int n_long, n_conv, per_conv;
    int runs[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];   /* seeds each level runs at */
    task *tasks;
    int is_shared;
    int nt, next, running, finished;
    pid_t pids[64];
    int pid_task[64];
    double started;      /* wall clock at the first fork */
};

static int by_weight(const void *a, const void *b)
{
    double x = ((const task *)a)->weight, y = ((const task *)b)->weight;
    return x < y ? 1 : x > y ? -1 : 0;
}

static void *shared(size_t bytes)
{
    void *p = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    return p == MAP_FAILED ? NULL : p;
}

/* Runs of one level (seeds BENCH_SEED + 0, 1, ... in order) as one: their samples together;
   the CPU and length of one run (the planner's figures per run). Failed runs are left out,
   and it says so. */
static void merge_runs(longrun_job *into, const longrun_job *const *runs, int count,
                       const char *name)
{
    int first = 0;
    while (first + 1 < count && !runs[first]->ok)
        first++;
    *into = *runs[first];
    double cpu = into->cpu_s;
    int merged = 1;
    for (int k = 0; k < count; k++) {
        const longrun_job *r = runs[k];
        if (!r->ok) {
            bench_progress("%s %s: the seed %d run failed; %s", name,
                           lava_cli_quality_name((lava_quality)r->level), BENCH_SEED + k,
                           runs[first]->ok ? "its row is the other seeds' alone"
                                           : "no run of this level finished");
            continue;
        }
        if (k == first)
            continue;
        bench_hist_merge(&into->height, &r->height);
        bench_hist_merge(&into->rise, &r->rise);
        bench_hist_merge(&into->fall, &r->fall);
        into->blob_sum += r->blob_sum;
        into->samples += r->samples;
        into->volume_sum += r->volume_sum;
        into->volume_samples += r->volume_samples;
        if (r->volume_blob_samples > 0)
            into->volume_worst = into->volume_blob_samples > 0
                                     ? fmax(into->volume_worst, r->volume_worst)
                                     : r->volume_worst;
        into->volume_blob_samples += r->volume_blob_samples;
        into->smooth_sum += r->smooth_sum;
        into->pool_over_half += r->pool_over_half;
        into->pool_lifted += r->pool_lifted;
        into->bulb_bare += r->bulb_bare;
        into->smooth_weight += r->smooth_weight;
        for (int k = 0; k < 2; k++) {
            into->aspect_sum[k] += r->aspect_sum[k];
            into->aspect_weight[k] += r->aspect_weight[k];
        }
        for (uint32_t i = 0; i < r->contacts && into->contacts < CONTACT_MAX_SAMPLES; i++)
            into->contact[into->contacts++] = r->contact[i];
        into->outside = r->outside > into->outside ? r->outside : into->outside;
        into->non_finite = r->non_finite > into->non_finite ? r->non_finite : into->non_finite;
        cpu += r->cpu_s;
        merged++;
    }
    into->cpu_s = cpu / merged;
}

static int by_value(const void *a, const void *b)
{
    float x = *(const float *)a, y = *(const float *)b;
    return (x > y) - (x < y);
}

/* The run's looks into a (NAN where nothing was measured). */
static void fill_looks(bench_accuracy *a, const longrun_job *j)
{
    a->volume_worst = j->volume_blob_samples > 0 ? j->volume_worst : NAN;
    a->smoothness = j->smooth_weight > 0 ? j->smooth_sum / j->smooth_weight : NAN;
    a->aspect_rise = j->aspect_weight[0] > 0 ? j->aspect_sum[0] / j->aspect_weight[0] : NAN;
    a->aspect_fall = j->aspect_weight[1] > 0 ? j->aspect_sum[1] / j->aspect_weight[1] : NAN;
    a->pool_cover = j->samples > 0 ? j->pool_over_half / j->samples : NAN;
    a->pool_lifted = j->samples > 0 ? j->pool_lifted / j->samples : NAN;
    a->bulb_bare = j->samples > 0 ? j->bulb_bare / j->samples : NAN;
    a->contact_max = a->contact_median = NAN;
    if (!j->contacts)
        return;
    static float sorted[CONTACT_MAX_SAMPLES];
    memcpy(sorted, j->contact, j->contacts * sizeof *sorted);
    qsort(sorted, j->contacts, sizeof *sorted, by_value);
    uint32_t n = j->contacts;
    a->contact_max = sorted[n - 1];
    a->contact_median = n % 2 ? sorted[n / 2] : 0.5 * ((double)sorted[n / 2 - 1] + sorted[n / 2]);
}

static void fill_accuracy(bench_accuracy *a, const longrun_job *j, const longrun_job *ultra)
{
    memset(a, 0, sizeof *a);
    a->err_lo = a->err_hi = NAN;
    if (!j->ok || !j->samples)
        return;
    a->done = 1;
    a->runs = 1;
    a->samples = j->samples;
    a->cpu_s = j->cpu_s;
    a->long_run = j->long_run;
    a->mean_height = bench_hist_mean(&j->height);
    a->mean_blobs = j->blob_sum / j->samples;
    a->mean_rise = bench_hist_mean(&j->rise);
    a->mean_fall = bench_hist_mean(&j->fall);
    a->volume_ratio = j->volume_samples ? j->volume_sum / j->volume_samples : NAN;
    fill_looks(a, j);
    a->outside_glass = j->outside;
    a->non_finite = j->non_finite;
    if (!ultra || !ultra->ok)
        return;
    a->w1_height = bench_hist_w1(&j->height, &ultra->height);
    a->w1_rise = bench_hist_w1(&j->rise, &ultra->rise);
    a->w1_fall = bench_hist_w1(&j->fall, &ultra->fall);
    const bench_hist *mine[3] = {&j->height, &j->rise, &j->fall};
    const bench_hist *theirs[3] = {&ultra->height, &ultra->rise, &ultra->fall};
    double parts[4];
    a->err_longrun = bench_long_run_error(mine, a->mean_blobs, theirs,
                                          ultra->blob_sum / ultra->samples, parts);
    a->err_height = parts[0];
    a->err_blobs = parts[1];
    a->err_rise = parts[2];
    a->err_fall = parts[3];
}

/* The interval of `point`, the long-run error of runs against ultra's runs, from their
   blocks (bench_error_interval); NAN when either side has none. */
static void error_interval(const longrun_job *const *runs, int count,
                           const longrun_job *const *ultra, int ultra_count, double point,
                           double *lo, double *hi)
{
    static const bench_block *mine[BENCH_DEFAULT_SEEDS * BENCH_INTERVAL_BLOCKS],
        *theirs[BENCH_DEFAULT_SEEDS * BENCH_INTERVAL_BLOCKS];
    int n = 0, nu = 0;
    const longrun_job *first = NULL;
    for (int k = 0; k < count; k++)
        for (int i = 0; runs[k]->ok && i < runs[k]->blocks; i++) {
            first = first ? first : runs[k];
            mine[n++] = &runs[k]->block[i];
        }
    for (int k = 0; k < ultra_count; k++)
        for (int i = 0; ultra[k]->ok && i < ultra[k]->blocks; i++)
            theirs[nu++] = &ultra[k]->block[i];
    *lo = *hi = NAN;
    if (!n || !nu)
        return;
    /* The same resamples on every machine and run: seeded by what is compared. */
    uint64_t seed = ((uint64_t)first->backend << 40) ^ ((uint64_t)first->level << 32) ^
                    (first->seed << 8) ^ (uint64_t)count ^
                    (uint64_t)lround(first->knob_value * 16);
    const bench_hist *bins[3] = {&first->height, &first->rise, &first->fall};
    bench_error_interval(mine, n, theirs, nu, bins, seed, point, lo, hi);
}

double bench_conv_warmup(const bench_config *c)
{
    return c->quick ? 5.0 : 60.0;
}

int bench_accuracy_tasks(const bench_config *c, char names[][64], int backends,
                         const int *selected, const double long_ms[][LAVA_QUALITY_COUNT],
                         const double *conv_ms, double *weights, int max)
{
    bench_pool *p = bench_accuracy_start(c, names, backends, selected, long_ms, conv_ms, 0);
    if (!p)
        return 0;
    int n = 0;
    for (; n < p->nt && n < max; n++)
        weights[n] = p->tasks[n].weight;
    bench_accuracy_finish(p, NULL, NULL, NULL, NULL, NULL);
    return n;
}

_Static_assert(BENCH_ULTRA_SEEDS <= BENCH_DEFAULT_SEEDS, "a level's slots hold ultra's runs");

/* How many seeds a level's long runs take: ultra BENCH_ULTRA_SEEDS, every other level
   BENCH_DEFAULT_SEEDS (below ultra they are cheap: a backend's twelve cost less than two runs
   of its ultra). Fixed by the level, so a rerun runs the same runs. */
static int level_runs(int q)
{
    return q == LAVA_QUALITY_ULTRA ? BENCH_ULTRA_SEEDS : BENCH_DEFAULT_SEEDS;
}

static task *add_task(bench_pool *p, int kind, int index, double weight)
{
    task *t = &p->tasks[p->nt++];
    *t = (task){kind, index, weight, ""};
    return t;
}

/* Whether any quality preset of the backend sets key. */
static int preset_sets(const lava_backend *be, const char *key)
{
    for (uint32_t i = 0; i < be->preset_count; i++)
        for (uint32_t k = 0; k < be->presets[i].value_count; k++)
            if (strcmp(be->presets[i].values[k].key, key) == 0)
                return 1;
    return 0;
}

/* Backend b's long runs: every level at its seeds, then the knob series from s (its scene at
   the default level; NULL: none): the step knob 2 and 4 times finer, and the amount of wax
   elements (the amount role, where the presets vary it) halved and doubled. */
static void queue_long_runs(bench_pool *p, int b, const double *long_ms, const lava_session *s)
{
    const bench_config *c = p->c;
    const char *name = p->names[b];
    longrun_job *base = &p->lj[b * LONG_PER_BACKEND];
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
        p->runs[b][q] = level_runs(q);
        for (int k = 0; k < p->runs[b][q]; k++) {
            longrun_job *j = &base[q * BENCH_DEFAULT_SEEDS + k];
            j->backend = b;
            j->level = q;
            j->seed = BENCH_SEED + (uint64_t)k;
            j->timed = k == 0 && (c->sections & BENCH_COSTS);
            task *t = add_task(p, 0, (int)(j - p->lj), long_ms[q] / 1000.0 * c->long_run);
            char seed[32] = "";
            if (k)
                snprintf(seed, sizeof seed, " (seed %llu)", (unsigned long long)j->seed);
            snprintf(t->label, sizeof t->label, "%s %s%s, %.0f simulated s", name,
                     lava_cli_quality_name((lava_quality)q), seed, c->long_run);
        }
    }
    if (!s)
        return;
    struct { char key[32]; double value, base, cost; } series[BENCH_SERIES_MAX];
    int n = 0, substeps;
    double step_base;
    char knob[32];
    if (step_knob(s, knob, &step_base, &substeps) == 0)
        for (int f = 2; f <= 4 && n < BENCH_SERIES_MAX; f *= 2) {
            snprintf(series[n].key, sizeof series[n].key, "%s", knob);
            series[n].value = step_base * f;
            series[n].base = step_base;
            series[n++].cost = f;
        }
    int amount = lava_params_role_index(s->backend, LAVA_ROLE_AMOUNT);
    if (amount >= 0 && preset_sets(s->backend, s->backend->params[amount].key)) {
        const lava_param_desc *pa = &s->backend->params[amount];
        double at = s->values.backend[amount];
        for (double f = 0.5; f <= 2 && n < BENCH_SERIES_MAX; f *= 4) {
            double v = pa->type == LAVA_PARAM_INT ? round(at * f) : at * f;
            if (v < pa->min || v > pa->max)
                continue;
            snprintf(series[n].key, sizeof series[n].key, "%.31s", pa->key);
            series[n].value = v;
            series[n].base = at;
            series[n++].cost = f;
        }
    }
    int def = (int)bench_default_level(name);
    for (int i = 0; i < n; i++) {
        longrun_job *j = &base[LONG_SERIES_FIRST + i];
        j->backend = b;
        j->level = def;
        j->seed = BENCH_SEED;
        snprintf(j->knob, sizeof j->knob, "%.31s", series[i].key);
        j->knob_value = series[i].value;
        j->knob_base = series[i].base;
        task *t = add_task(p, 0, (int)(j - p->lj),
                           long_ms[def] / 1000.0 * c->long_run * series[i].cost);
        snprintf(t->label, sizeof t->label, "%s %s with %s=%g, %.0f simulated s", name,
                 lava_cli_quality_name((lava_quality)def), j->knob, j->knob_value, c->long_run);
    }
}

/* Backend b's convergence study from s, its scene at the default level. */
static void queue_conv_runs(bench_pool *p, int b, double conv_ms, const lava_session *s)
{
    const bench_config *c = p->c;
    double base = 0;
    char knob[32];
    int substeps = 0;
    if (step_knob(s, knob, &base, &substeps) != 0)
        return;
    for (int k = 0; k < p->per_conv; k++) {
        conv_job *j = &p->cj[b * p->per_conv + k];
        j->backend = b;
        j->index = k;
        /* The reference is four times finer than the finest tested step. */
        j->knob_value = base * pow(2.0, k < c->halvings ? k : c->halvings + 1);
        j->step = substeps ? LAVA_PHYSICS_STEP / j->knob_value : 1.0 / j->knob_value;
        /* Its cost grows with the step count, from the default level's. */
        double steps = substeps ? j->knob_value : j->knob_value * LAVA_PHYSICS_STEP;
        task *t = add_task(p, 1, b * p->per_conv + k,
                           conv_ms / 1000.0 * (bench_conv_warmup(c) + CONV_HORIZON * steps));
        snprintf(t->label, sizeof t->label, "%s %s=%g for %.0f s", p->names[b], knob,
                 j->knob_value, CONV_HORIZON);
    }
}

bench_pool *bench_accuracy_start(const bench_config *c, char names[][64], int backends,
                                 const int *selected,
                                 const double long_ms[][LAVA_QUALITY_COUNT],
                                 const double *conv_ms, int allocate_runs)
{
    bench_pool *p = calloc(1, sizeof *p);
    if (!p)
        return NULL;
    p->c = c;
    p->names = names;
    p->backends = backends;
    p->selected = selected;
    p->per_conv = c->halvings + 1;
    p->n_long = backends * LONG_PER_BACKEND;
    p->n_conv = backends * p->per_conv;
    /* Planning only needs the tasks and their weights, not the large shared results. */
    if (allocate_runs) {
        p->lj = shared((size_t)p->n_long * sizeof *p->lj);
        p->cj = shared((size_t)p->n_conv * sizeof *p->cj);
    } else {
        p->lj = calloc((size_t)p->n_long, sizeof *p->lj);
        p->cj = calloc((size_t)p->n_conv, sizeof *p->cj);   /* untouched pages */
    }
    p->is_shared = allocate_runs;
    p->tasks = calloc((size_t)(p->n_long + p->n_conv), sizeof *p->tasks);
    if (!p->lj || !p->cj || !p->tasks) {
        bench_progress("accuracy: out of memory");
        bench_accuracy_finish(p, NULL, NULL, NULL, NULL, NULL);
        return NULL;
    }
    int long_runs = (c->sections & BENCH_LONG) != 0, conv_runs = (c->sections & BENCH_CONV) != 0;
    for (int b = 0; b < backends && (long_runs || conv_runs); b++) {
        if (!selected[b])
            continue;
        lava_session s;
        char err[8192];
        int opened = bench_scene_open(&s, names[b], LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0,
                                      BENCH_SEED, err, sizeof err) == 0;
        if (long_runs)
            queue_long_runs(p, b, long_ms[b], opened ? &s : NULL);
        if (conv_runs && opened)
            queue_conv_runs(p, b, conv_ms[b], &s);
        if (opened)
            bench_scene_close(&s);
    }
    qsort(p->tasks, (size_t)p->nt, sizeof *p->tasks, by_weight);
    return p;
}

static double wall_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

int bench_pool_poll(bench_pool *p, int limit, int block)
{
    if (!p)
        return 0;
    if (limit > (int)(sizeof p->pids / sizeof p->pids[0]))
        limit = (int)(sizeof p->pids / sizeof p->pids[0]);
    for (;;) {
        while (p->running < limit && p->next < p->nt) {
            fflush(NULL);
            if (!p->finished && !p->running)
                p->started = wall_now();
            pid_t pid = fork();
            if (pid == 0) {
                task *t = &p->tasks[p->next];
                if (t->kind == 0)
                    run_longrun(p->c, p->names[p->lj[t->index].backend], &p->lj[t->index],
                                t->weight, 0);
                else
                    run_conv(p->c, p->names[p->cj[t->index].backend], &p->cj[t->index]);
                _exit(0);
            }
            if (pid < 0)
                break;
            int slot = 0;
            while (p->pids[slot])
                slot++;
            p->pids[slot] = pid;
            p->pid_task[slot] = p->next;
            bench_progress("accuracy %d/%d: %s (about %.0f s CPU)", p->next + 1, p->nt,
                           p->tasks[p->next].label, p->tasks[p->next].weight);
            p->next++;
            p->running++;
        }
        if (!p->running)
            return 0;
        int status;
        struct rusage ru;
        pid_t pid = wait4(-1, &status, block ? 0 : WNOHANG, &ru);
        if (pid <= 0)
            return p->nt - p->finished;
        for (int slot = 0; slot < (int)(sizeof p->pids / sizeof p->pids[0]); slot++)
            if (p->pids[slot] == pid) {
                const task *t = &p->tasks[p->pid_task[slot]];
                double cpu = (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 +
                             (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6;
                if (t->kind == 0)
                    p->lj[t->index].cpu_s = cpu;
                p->pids[slot] = 0;
                p->running--;
                p->finished++;
                if (cpu >= 5.0 || p->finished == p->nt)
                    bench_progress("accuracy: done %s: %.0f s CPU (planned %.0f); %d of %d "
                                   "left, %.1f min since the first", t->label, cpu, t->weight,
                                   p->nt - p->finished, p->nt, (wall_now() - p->started) / 60);
                break;
            }
        if (block && p->finished >= p->nt)
            return 0;
        if (block)
            continue;
    }
}

/* A level's runs (seeds in order) as pointers into out; how many. */
static int level_jobs(const bench_pool *p, int b, int q, const longrun_job **out)
{
    const longrun_job *base = &p->lj[b * LONG_PER_BACKEND + q * BENCH_DEFAULT_SEEDS];
    for (int k = 0; k < p->runs[b][q]; k++)
        out[k] = &base[k];
    return p->runs[b][q];
}

/* Backend b's long-run figures: each level's runs pooled against ultra's, with its interval;
   the noise floor; the knob series. */
static void finish_long_runs(const bench_pool *p, int b, bench_accuracy *acc,
                             bench_accuracy *noise, bench_series_point *series)
{
    const char *name = p->names[b];
    /* Large (three histograms and the blocks each), so not on the stack. */
    static longrun_job ultra, pooled;
    const longrun_job *ultra_runs[BENCH_DEFAULT_SEEDS], *runs[BENCH_DEFAULT_SEEDS];
    int ultra_count = level_jobs(p, b, LAVA_QUALITY_ULTRA, ultra_runs);
    merge_runs(&ultra, ultra_runs, ultra_count, name);
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
        int count = level_jobs(p, b, q, runs);
        if (q == LAVA_QUALITY_ULTRA) {
            fill_accuracy(&acc[q], &ultra, &ultra);
            acc[q].err_lo = acc[q].err_hi = 0;
        } else {
            merge_runs(&pooled, runs, count, name);
            fill_accuracy(&acc[q], &pooled, &ultra);
            error_interval(runs, count, ultra_runs, ultra_count, acc[q].err_longrun,
                           &acc[q].err_lo, &acc[q].err_hi);
        }
        acc[q].runs = 0;
        for (int k = 0; k < count; k++)
            acc[q].runs += runs[k]->ok;
    }
    /* Noise floor: one run of the default level against the other. */
    int def = (int)bench_default_level(name);
    level_jobs(p, b, def, runs);
    fill_accuracy(noise, runs[1], runs[0]);
    error_interval(&runs[1], 1, &runs[0], 1, noise->err_longrun, &noise->err_lo,
                   &noise->err_hi);
    for (int i = 0; i < BENCH_SERIES_MAX; i++) {
        bench_series_point *pt = &series[i];
        const longrun_job *j = &p->lj[b * LONG_PER_BACKEND + LONG_SERIES_FIRST + i];
        memset(pt, 0, sizeof *pt);
        if (!j->knob[0])
            continue;
        snprintf(pt->knob, sizeof pt->knob, "%s", j->knob);
        pt->value = j->knob_value;
        pt->base = j->knob_base;
        fill_accuracy(&pt->acc, j, &ultra);
        error_interval(&j, 1, ultra_runs, ultra_count, pt->acc.err_longrun, &pt->acc.err_lo,
                       &pt->acc.err_hi);
    }
}

void bench_accuracy_finish(bench_pool *p, bench_accuracy acc[][LAVA_QUALITY_COUNT],
                           bench_accuracy *noise, bench_series_point series[][BENCH_SERIES_MAX],
                           bench_convergence *conv,
                           bench_level_timing timing[][LAVA_QUALITY_COUNT])
{
    if (!p)
        return;
    int ran = p->tasks && p->is_shared && acc;
    while (ran && bench_pool_poll(p, p->c->jobs, 1) > 0)
        ;
    const bench_config *c = p->c;
    for (int b = 0; ran && b < p->backends; b++) {
        if (!p->selected[b])
            continue;
        const longrun_job *base = &p->lj[b * LONG_PER_BACKEND];
        if (c->sections & BENCH_LONG)
            finish_long_runs(p, b, acc[b], &noise[b], series[b]);
        for (int q = 0; q < LAVA_QUALITY_COUNT && timing; q++) {
            const longrun_job *j = &base[q * BENCH_DEFAULT_SEEDS];
            if (j->timed && j->ok)
                timing[b][q] = j->timing;
        }
        if (!(c->sections & BENCH_CONV))
            continue;
        bench_convergence *cv = &conv[b];
        memset(cv, 0, sizeof *cv);
        const conv_job *ref = &p->cj[b * p->per_conv + c->halvings];
        if (!ref->ok)
            continue;
        snprintf(cv->knob, sizeof cv->knob, "%s", ref->knob);
        cv->finest = ref->step;
        for (int k = 0; k < c->halvings && k < 8; k++) {
            const conv_job *j = &p->cj[b * p->per_conv + k];
            cv->step[k] = j->step;
            cv->rms[k] = j->ok ? (nearest_rms(j, ref) + nearest_rms(ref, j)) / 2 : NAN;
            cv->count = k + 1;
        }
        for (int k = 0; k < cv->count; k++)
            cv->order[k] = k + 1 < cv->count && cv->rms[k] > 0 && cv->rms[k + 1] > 0
                               ? log2(cv->rms[k] / cv->rms[k + 1]) : NAN;
    }
    if (p->is_shared) {
        if (p->lj)
            munmap(p->lj, (size_t)p->n_long * sizeof *p->lj);
        if (p->cj)
            munmap(p->cj, (size_t)p->n_conv * sizeof *p->cj);
    } else {
        free(p->lj);
        free(p->cj);
    }
    free(p->tasks);
    free(p);
}
