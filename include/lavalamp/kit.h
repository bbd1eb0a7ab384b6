/* lavalamp backend kit: what every backend shares (struct-size guard, create-time checks, frame
   and stats helpers, wax constants, diagnostic colours, stage timing); C11 and C++17. */
#ifndef LAVALAMP_KIT_H
#define LAVALAMP_KIT_H

/* Written in the common subset of C11 and C++17, static inline only: each backend is its own
   shared object and exports nothing but its descriptor. Nothing here is part of the ABI. */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include <time.h>

#include "lavalamp/backend.h"
#include "lavalamp/error.h"

#ifdef __cplusplus
#define LAVA_KIT_ISFINITE(x) std::isfinite(x)
#include <cmath>
#else
#define LAVA_KIT_ISFINITE(x) isfinite(x)
#endif

/* ---- The struct-size guard ------------------------------------------------------------------ */

/* Does a struct the host sized with struct_size cover `field`? (The ABI rule: read or write a
   field only when it does.) */
#define LAVA_KIT_COVERS(ptr, type, field) \
    ((ptr)->struct_size >= offsetof(type, field) + sizeof((ptr)->field))

/* One --quality level from a static array of lava_preset_value. */
#define LAVA_KIT_PRESET(name, values) {name, values, sizeof values / sizeof values[0]}

/* ---- Wax and lamp constants the backends share (docs/BACKENDS.md, "Writing a backend") ------- */

#define LAVA_KIT_GRAVITY 981.0     /* cm/s^2 */
#define LAVA_KIT_RHO_COLD 1.02     /* cold wax density / liquid density */
#define LAVA_KIT_EXPANSION 0.04    /* molten wax is this much less dense than cold wax */
#define LAVA_KIT_MELT_T 0.4        /* the density falls around this temperature ... */
#define LAVA_KIT_MELT_RANGE 0.15   /* ... over +-this (a smooth step) */
#define LAVA_KIT_BULB_WARMUP 30.0  /* s: time constant of the bulb and base warming up */
#define LAVA_KIT_BULB_POWER 25.0   /* W: the bulb the heating rates are given for */
#define LAVA_KIT_SETTLED_SPEED 0.2 /* cm/s: a blob rising slower than this has settled */
/* A drop moving at vy cm/s is exp(k vy) times as tall as wide, k in s/cm rising and
   falling, kept between SHAPE_MIN and its inverse: the report's shape cue (rising blobs drawn
   out, falling ones flattened). */
#define LAVA_KIT_SHAPE_RISE 0.04
#define LAVA_KIT_SHAPE_FALL 0.08
#define LAVA_KIT_SHAPE_MIN 0.6

/* Height over width of a drop moving at vy cm/s by the law above (1 at rest). */
static inline double lava_kit_drop_aspect(double vy)
{
    double a = exp((vy > 0.0 ? LAVA_KIT_SHAPE_RISE : LAVA_KIT_SHAPE_FALL) * vy);
    return fmin(fmax(a, LAVA_KIT_SHAPE_MIN), 1.0 / LAVA_KIT_SHAPE_MIN);
}
/* The room: the liquid's temperatures a backend models are for a room at REFERENCE C; a room
   SPAN C warmer raises them by one unit of wax temperature (0 cold wax, 1 full heat, melting
   at 0.4), and a colder one lowers them. */
#define LAVA_KIT_ROOM_REFERENCE 21.0
#define LAVA_KIT_ROOM_SPAN 40.0
#define LAVA_KIT_RECONTACT 0.5     /* s apart before the same two blobs collide anew */

/* ---- Create-time checks -------------------------------------------------------------------- */

/* What lava_kit_check_lamp checks beyond the glass and the bulb (each backend reads its own). */
enum {
    LAVA_KIT_LAMP_MAX_RADIUS = 1u << 0,  /* bottle.max_radius in (0, 1e4] cm */
    LAVA_KIT_LAMP_WAX_VOLUME = 1u << 1,  /* wax_volume > 0 and finite */
    LAVA_KIT_LAMP_WAX_FRACTION = 1u << 2 /* wax_fraction in (0, 0.5] */
};

/* Checks what the host hands over beyond what it promises to have validated: a lamp struct
   at least as new as the backend's, a finite glass no taller than 1e4 cm, `checks` (the
   LAVA_KIT_LAMP_* bits) and a finite bulb power >= 0. Returns 0, or -1 with a one-line reason
   starting with `name`. */
static inline int lava_kit_check_lamp(const lava_lamp *lamp, const char *name, unsigned checks,
                                      char *err, size_t n)
{
    if (!lamp || !LAVA_KIT_COVERS(lamp, lava_lamp, bulb_power))
        return lava_fail(err, n, "%s: no lamp, or an older lamp struct than this backend knows",
                         name);
    const lava_bottle *b = &lamp->bottle;
    if (!(b->height > 0.0) || !LAVA_KIT_ISFINITE(b->height) || b->height > 1e4)
        return lava_fail(err, n, "%s: bottle height must be in (0, 1e4] cm, got %g", name,
                         b->height);
    if (b->degree < 0 || b->degree > LAVA_BOTTLE_MAX_DEGREE)
        return lava_fail(err, n, "%s: bottle degree must be 0..%d, got %d", name,
                         LAVA_BOTTLE_MAX_DEGREE, b->degree);
    for (int i = 0; i <= b->degree; i++)
        if (!LAVA_KIT_ISFINITE(b->coeff[i]))
            return lava_fail(err, n, "%s: bottle coefficient %d is not finite", name, i);
    if ((checks & LAVA_KIT_LAMP_MAX_RADIUS) &&
        (!(b->max_radius > 0.0) || !LAVA_KIT_ISFINITE(b->max_radius) || b->max_radius > 1e4))
        return lava_fail(err, n, "%s: bottle max_radius must be in (0, 1e4] cm, got %g", name,
                         b->max_radius);
    if ((checks & LAVA_KIT_LAMP_WAX_VOLUME) &&
        (!(lamp->wax_volume > 0.0) || !LAVA_KIT_ISFINITE(lamp->wax_volume)))
        return lava_fail(err, n, "%s: wax_volume must be positive, got %g cm^3", name,
                         lamp->wax_volume);
    if ((checks & LAVA_KIT_LAMP_WAX_FRACTION) &&
        (!(lamp->wax_fraction > 0.0) || !(lamp->wax_fraction <= 0.5)))
        return lava_fail(err, n, "%s: wax_fraction must be in (0, 0.5], got %g", name,
                         lamp->wax_fraction);
    if (!(lamp->bulb_power >= 0.0) || !LAVA_KIT_ISFINITE(lamp->bulb_power))
        return lava_fail(err, n, "%s: bulb_power must be >= 0 W, got %g", name,
                         lamp->bulb_power);
    if (LAVA_KIT_COVERS(lamp, lava_lamp, room_temperature) &&
        (!(lamp->room_temperature >= -50.0 && lamp->room_temperature <= 80.0)))
        return lava_fail(err, n, "%s: room_temperature must be in [-50, 80] C, got %g", name,
                         lamp->room_temperature);
    return 0;
}

/* The backend's own copy of the host's lamp: what the host's struct covers, and a room at
   the reference temperature where it is older than ABI 1.5. */
static inline void lava_kit_copy_lamp(lava_lamp *dst, const lava_lamp *src)
{
    size_t size = src->struct_size < sizeof *dst ? src->struct_size : sizeof *dst;
    memset(dst, 0, sizeof *dst);
    memcpy(dst, src, size);
    if (!LAVA_KIT_COVERS(src, lava_lamp, room_temperature))
        dst->room_temperature = LAVA_KIT_ROOM_REFERENCE;
    dst->struct_size = sizeof *dst;
}

/* How much warmer (in units of wax temperature) the room makes the liquid than the one the
   backend's liquid temperatures are given for. */
static inline double lava_kit_room_shift(const lava_lamp *lamp)
{
    return (lamp->room_temperature - LAVA_KIT_ROOM_REFERENCE) / LAVA_KIT_ROOM_SPAN;
}

/* Is v a value parameter d accepts (finite, in range, whole unless a float)? */
static inline int lava_kit_param_ok(const lava_param_desc *d, double v)
{
    return LAVA_KIT_ISFINITE(v) && v >= d->min && v <= d->max &&
           (d->type == LAVA_PARAM_FLOAT || v == floor(v));
}

/* Checks the create info: complete, its lamp (lava_kit_check_lamp with `checks`) and one
   accepted value per parameter of the table. Clears err first. Returns 0, or -1 with the
   reason (naming the parameter and its range if that is it). */
static inline int lava_kit_check_create(const lava_create_info *info, const char *name,
                                        unsigned checks, const lava_param_desc *params,
                                        uint32_t count, char *err, size_t n)
{
    if (err && n)
        err[0] = '\0';
    if (!info || !LAVA_KIT_COVERS(info, lava_create_info, seed) || !info->params)
        return lava_fail(err, n, "%s: incomplete create info", name);
    if (lava_kit_check_lamp(info->lamp, name, checks, err, n) != 0)
        return -1;
    for (uint32_t i = 0; i < count; i++) {
        const lava_param_desc *d = &params[i];
        double v = info->params[i];
        if (!lava_kit_param_ok(d, v))
            return lava_fail(err, n, "%s: %s must be %s between %g and %g, got %g", name,
                             d->key, d->type == LAVA_PARAM_FLOAT ? "a number" : "a whole number",
                             d->min, d->max, v);
    }
    return 0;
}

/* Checks a set_param call: a sim, a parameter of the table, live, and a value it accepts.
   Returns 0, or -1 with the reason. */
static inline int lava_kit_check_set_param(const void *sim, const char *name,
                                           const lava_param_desc *params, uint32_t count,
                                           uint32_t index, double value, char *err, size_t n)
{
    if (!sim || index >= count)
        return lava_fail(err, n, "%s: no parameter %u", name, index);
    const lava_param_desc *d = &params[index];
    if (!d->live)
        return lava_fail(err, n, "%s: %s is fixed at creation (restart to change it)", name,
                         d->key);
    if (!lava_kit_param_ok(d, value))
        return lava_fail(err, n, "%s: %s must be between %g and %g", name, d->key, d->min,
                         d->max);
    return 0;
}

/* ---- Frames ---------------------------------------------------------------------------------- */

/* Starts fill_frame: 0 if the host's frame is too old to fill, else clears every array (the
   host zeroes it, but a backend does not rely on that) and returns 1. */
static inline int lava_kit_frame_begin(lava_frame *frame)
{
    if (!frame || frame->struct_size < offsetof(lava_frame, sim_time) + sizeof(double))
        return 0;
    frame->flags = 0;
    frame->groups = NULL; frame->group_count = 0;
    frame->meshes = NULL; frame->mesh_count = 0;
    frame->points = NULL; frame->point_count = 0;
    frame->lines = NULL; frame->line_count = 0;
    frame->boxes = NULL; frame->box_count = 0;
    return 1;
}

/* The LAVA_WANT_* bits of a demand (0 when there is none or it is too old to say). */
static inline uint32_t lava_kit_wants(const lava_demand *demand)
{
    return demand && LAVA_KIT_COVERS(demand, lava_demand, wants) ? demand->wants : 0;
}

/* Lays out a frame's metaball groups, one per blob, for n elements in blobs blob[i] < count:
   start (count + 1 entries of scratch) becomes each blob's first slot in balls, and groups[c]
   blob c's run with its id. The caller then writes element i at balls[start[blob[i]]++]. */
static inline void lava_kit_group_balls(uint32_t *start, const uint32_t *blob, uint32_t n,
                                        const uint32_t *blob_id, uint32_t count,
                                        const lava_ball *balls, lava_metaball_group *groups)
{
    memset(start, 0, ((size_t)count + 1) * sizeof *start);
    for (uint32_t i = 0; i < n; i++)
        start[blob[i] + 1]++;
    for (uint32_t c = 0; c < count; c++)
        start[c + 1] += start[c];
    for (uint32_t c = 0; c < count; c++) {
        groups[c].balls = balls + start[c];
        groups[c].ball_count = start[c + 1] - start[c];
        groups[c].blob_id = blob_id[c];
    }
}

/* Diagnostic colour of a wax element at temperature t (0..1): blue when cold, red when hot. */
static inline void lava_kit_point_rgb(float rgb[3], float t)
{
    rgb[0] = 0.2f + 0.8f * t;
    rgb[1] = 0.25f * (1.0f - t);
    rgb[2] = 1.0f - 0.9f * t;
}

/* Diagnostic colour of a bond whose two ends have mean temperature t: grey to orange. */
static inline void lava_kit_bond_rgb(float rgb[3], float t)
{
    rgb[0] = 0.5f + 0.5f * t;
    rgb[1] = 0.5f;
    rgb[2] = 0.5f - 0.3f * t;
}

/* Diagnostic colour of a surface vertex at temperature t (0..1): blue when cold, red when hot,
   a little paler than a point's. */
static inline void lava_kit_vertex_rgb(float rgb[3], double t)
{
    rgb[0] = (float)(0.25 + 0.75 * t);
    rgb[1] = (float)(0.3 * (1.0 - t) + 0.2 * t);
    rgb[2] = (float)(1.0 - 0.85 * t);
}

/* ---- Blobs as union-find components ------------------------------------------------------- */

/* Puts each of n nodes in a set of its own. */
static inline void lava_kit_uf_reset(uint32_t *parent, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        parent[i] = i;
}

/* Root of i's set, halving the path on the way. */
static inline uint32_t lava_kit_uf_find(uint32_t *parent, uint32_t i)
{
    while (parent[i] != i) {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    return i;
}

/* Joins the sets of a and b; the root is the smaller index, so the forest does not depend on
   the order of the calls' arguments. Returns 1 if they were apart. */
static inline int lava_kit_uf_unite(uint32_t *parent, uint32_t a, uint32_t b)
{
    a = lava_kit_uf_find(parent, a);
    b = lava_kit_uf_find(parent, b);
    if (a == b)
        return 0;
    if (a < b)
        parent[b] = a;
    else
        parent[a] = b;
    return 1;
}

/* Writes each node's component, numbered 0, 1, ... in order of each component's smallest node
   (so the numbering is deterministic), and returns the number of components. */
static inline uint32_t lava_kit_uf_label(uint32_t *parent, uint32_t n, uint32_t *comp)
{
    uint32_t count = 0;
    for (uint32_t i = 0; i < n; i++) {
        uint32_t r = lava_kit_uf_find(parent, i);
        /* Roots are the smallest index of their set, so a root is met before its members. */
        comp[i] = r == i ? count++ : comp[r];
    }
    return count;
}

/* ---- Collisions -------------------------------------------------------------------------- */

/* The collision memory: blob pairs (ids, lower first, as one key) remembered as touching, and
   when they last did. Merges this pass's touching pairs cur[0..nc) (sorted, unique) at time now
   into the remembered prev/prev_time[0..np) (sorted), writing the new memory (sorted, at most
   cap) into mem/mem_time: a pair touching now is remembered from now, one not touching is
   forgotten once LAVA_KIT_RECONTACT has passed. Adds to *fresh the pairs touching now that
   did not within LAVA_KIT_RECONTACT (collisions) and returns the new memory's size. */
static inline uint32_t lava_kit_contacts_merge(const uint64_t *prev, const double *prev_time,
                                               uint32_t np, const uint64_t *cur, uint32_t nc,
                                               double now, uint64_t *mem, double *mem_time,
                                               uint32_t cap, uint64_t *fresh)
{
    uint32_t p = 0, q = 0, out = 0;
    while ((p < np || q < nc) && out < cap) {
        if (q < nc && (p >= np || cur[q] < prev[p])) {
            (*fresh)++;
            mem[out] = cur[q++];
            mem_time[out++] = now;
        } else if (q < nc && cur[q] == prev[p]) {
            if (now - prev_time[p] > LAVA_KIT_RECONTACT)
                (*fresh)++;
            mem[out] = cur[q++];
            mem_time[out++] = now;
            p++;
        } else {
            if (now - prev_time[p] <= LAVA_KIT_RECONTACT) {
                mem[out] = prev[p];
                mem_time[out++] = prev_time[p];
            }
            p++;
        }
    }
    return out;
}

/* ---- Stats -------------------------------------------------------------------------------- */

/* Writes the counters every backend keeps (substeps only where the host's struct has them). */
static inline void lava_kit_stats_counters(lava_stats *st, double sim_time, uint32_t blob_count,
                                           uint64_t splits, uint64_t merges, uint64_t collisions,
                                           uint64_t outside, uint64_t non_finite,
                                           uint64_t substeps)
{
    st->sim_time = sim_time;
    st->blob_count = blob_count;
    st->splits = splits;
    st->merges = merges;
    st->collisions = collisions;
    st->outside_glass = outside;
    st->non_finite = non_finite;
    if (LAVA_KIT_COVERS(st, lava_stats, substeps))
        st->substeps = substeps;
}

/* What a backend of equal wax elements (particles, bodies) sums over them for get_stats. */
typedef struct lava_kit_tally {
    double sum_y, top, speed, temp; /* over the finite elements: heights, top, speeds, T */
    uint64_t outside, bad;          /* elements outside the glass, not finite */
    uint32_t pool;                  /* elements of the pool (the largest grounded blob) */
    double centre_top, rim_top;     /* the pool's highest element near the axis, near the glass */
} lava_kit_tally;

/* An empty tally: no top yet (0) and no pool element seen (-inf). */
static inline lava_kit_tally lava_kit_tally_begin(void)
{
    lava_kit_tally t;
    t.sum_y = t.top = t.speed = t.temp = 0.0;
    t.outside = t.bad = 0;
    t.pool = 0;
    t.centre_top = t.rim_top = -INFINITY;
    return t;
}

/* The pool: the largest blob with an element on the bottom (grounded[c] != 0), its size in
   *size. Returns its index, or UINT32_MAX when no blob is grounded. */
static inline uint32_t lava_kit_pool_blob(const uint8_t *grounded, const uint32_t *blob_size,
                                          uint32_t blob_count, uint32_t *size)
{
    uint32_t pool = 0, pool_blob = UINT32_MAX;
    for (uint32_t c = 0; c < blob_count; c++)
        if (grounded[c] && blob_size[c] > pool) {
            pool = blob_size[c];
            pool_blob = c;
        }
    *size = pool;
    return pool_blob;
}

/* Writes the means of n equal elements from their tally (the top capped at the glass's height)
   and the pool's dome where both its parts were seen. */
static inline void lava_kit_stats_means(lava_stats *st, const lava_kit_tally *t, uint32_t n,
                                        double height)
{
    double dn = (double)n;
    st->wax_centre_height = t->sum_y / dn;
    st->pool_fraction = t->pool / dn;
    st->highest_wax = t->top > height ? height : t->top;
    st->mean_speed = t->speed / dn;
    st->mean_temperature = t->temp / dn;
    if (LAVA_KIT_COVERS(st, lava_stats, pool_dome) && LAVA_KIT_ISFINITE(t->centre_top) &&
        LAVA_KIT_ISFINITE(t->rim_top))
        st->pool_dome = t->centre_top - t->rim_top;
}

/* ---- Stage timing ---------------------------------------------------------------------------- */

/* Seconds on the monotonic clock (for timing only: never let it reach the physics). */
static inline double lava_kit_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Time spent in each stage of a backend's step since create, indexed by its stage enum. */
typedef struct lava_kit_profile {
    double seconds[LAVA_STATS_MAX_STAGES];
} lava_kit_profile;

/* Ends a stage begun at *t (a lava_kit_now() reading): adds the time since to `stage` and
   moves *t on, so the next stage starts there without another clock read. */
static inline void lava_kit_lap(lava_kit_profile *p, int stage, double *t)
{
    double now = lava_kit_now();
    p->seconds[stage] += now - *t;
    *t = now;
}

/* Reports the profile's first `count` stages under `names` (static strings) into stats, if the
   host's struct covers them (ABI 1.4). */
static inline void lava_kit_report_stages(const lava_kit_profile *p, const char *const *names,
                                          uint32_t count, lava_stats *st)
{
    if (!LAVA_KIT_COVERS(st, lava_stats, stages))
        return;
    if (count > LAVA_STATS_MAX_STAGES)
        count = LAVA_STATS_MAX_STAGES;
    for (uint32_t k = 0; k < count; k++) {
        st->stages[k].name = names[k];
        st->stages[k].seconds = p->seconds[k];
    }
    st->stage_count = count;
}

#endif
