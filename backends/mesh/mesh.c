/* Mesh backend: the exported descriptor and its lifecycle: create (a cold, flat pool), the step
   pipeline with births from and absorptions into the pool, frames of meshes, stats, destroy. */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const lava_param_desc lava_mh_params[LAVA_MHP_COUNT] = {
    [LAVA_MHP_BLOBS] = {"blobs",
        "most blobs out of the pool at once (cost grows linearly)",
        LAVA_PARAM_INT, 1, LAVA_MH_MAX_BLOBS, 6, 0},
    [LAVA_MHP_LEVEL] = {"level",
        "icosphere subdivisions per blob: 0, 1, 2, 3 give 20, 80, 320, 1280 faces",
        LAVA_PARAM_INT, 0, 3, 2, 0},
    [LAVA_MHP_EDGE_STIFFNESS] = {"edge_stiffness",
        "lengthwise edge spring, 1/s^2 on the blob's scale (x (radius/edge)^2 per edge)",
        LAVA_PARAM_FLOAT, 0, 1e4, 20, 1},
    [LAVA_MHP_DIRECTION_STIFFNESS] = {"direction_stiffness",
        "spring towards each edge's rest direction in the blob's frame, 1/s^2 on its scale",
        LAVA_PARAM_FLOAT, 0, 1e4, 12, 1},
    [LAVA_MHP_PRESSURE] = {"pressure",
        "volume pressure, 1/s^2: a volume strain e pushes the surface out at e*pressure*radius",
        LAVA_PARAM_FLOAT, 0, 1e4, 2000, 1},
    [LAVA_MHP_DAMPING] = {"damping",
        "edge dashpot, 1/s on the blob's scale (x (radius/edge)^2): how fast ripples die",
        LAVA_PARAM_FLOAT, 0, 10, 0.15, 1},
    [LAVA_MHP_HEAT] = {"heat",
        "bulb heating scale (1 = 0.5/s towards full heat at the bulb's focus, at 25 W)",
        LAVA_PARAM_FLOAT, 0, 1e6, 1.0, 1},
    [LAVA_MHP_COOLING] = {"cooling",
        "rate at which wax cools towards the liquid's temperature, 1/s",
        LAVA_PARAM_FLOAT, 0, 100, 0.1, 1},
    [LAVA_MHP_SUBSTEPS] = {"substeps",
        "least physics substeps per step (more are taken when the stiffness needs them)",
        LAVA_PARAM_INT, 1, 1000, 1, 1},
    [LAVA_MHP_BLOB_COUNT] = {"blob_count",
        "blobs held out of the pool from the start, none born or melted (0 = the heat decides; "
        "for benchmarks)",
        LAVA_PARAM_INT, 0, LAVA_MH_MAX_BLOBS, 0, 0},
    [LAVA_MHP_START_SPREAD] = {"start_spread",
        "how far apart the blob_count blobs start: 1 = spread up the glass, 0 = all at one point "
        "(a stress test)",
        LAVA_PARAM_FLOAT, 0, 1, 1, 0},
};

static void mm_destroy(lava_sim *s)
{
    if (!s)
        return;
    for (int i = 0; i < LAVA_MH_MAX_BLOBS; i++)
        lava_mh_blob_free(&s->blobs[i]);
    lava_mh_pool_free(&s->pool);
    lava_mh_template_free(&s->tpl);
    free(s->fverts);
    free(s->fmeshes);
    free(s->fpoints);
    free(s->flines);
    free(s->fboxes);
    free(s->fnormals);
    free(s->work);
    free(s);
}

/* blob_count > 0: the pool gives that many blobs their wax (keeping its reserve) and they start
   free, in layers of three up the glass above it, or all at one point on the axis half-way up
   (start_spread scales between the two), at seeded temperatures so some rise and some sink.
   Otherwise the pool holds all the wax. */
static void mm_place_forced(lava_sim *s)
{
    uint32_t n = s->forced_blobs;
    double wax = s->lamp.wax_volume;
    double each = n ? fmin(s->blob_volume, (1.0 - LAVA_MH_POOL_RESERVE) * wax / n) : 0.0;
    lava_mh_pool_init(s, wax - n * each);
    if (!n)
        return;
    const lava_bottle *bot = &s->lamp.bottle;
    double r = cbrt(each / s->tpl.unit_volume), m = 2.0 * LAVA_MH_WALL_MARGIN;
    double y_lo = fmin(s->pool.top_max + r + m, bot->height - r - m), y_hi = bot->height - r - m;
    double one[3] = {0.0, 0.5 * (y_lo + y_hi), 0.0}, spread = s->param[LAVA_MHP_START_SPREAD];
    for (uint32_t k = 0; k < n; k++) {
        uint32_t layer = k / 3;
        double y = y_lo + fmod(layer * 2.1 * r, fmax(y_hi - y_lo, 1e-9));
        double ang = 2.0 * LAVA_MH_PI * (k % 3) / 3.0 + layer * LAVA_MH_PI / 3.0;
        double rho = fmax(0.0, fmin(1.2 * r, lava_mh_inner_radius(s, y) - r - m));
        double at[3] = {rho * cos(ang), y, rho * sin(ang)}, c[3];
        for (int i = 0; i < 3; i++)
            c[i] = one[i] + spread * (at[i] - one[i]);
        lava_mh_spawn(s, c, each, lava_prng_uniform(&s->rng), 0);
    }
}

static lava_sim *mm_create(const lava_create_info *info, char *err, size_t err_size)
{
    if (lava_kit_check_create(info, "mesh", LAVA_KIT_LAMP_WAX_VOLUME, lava_mh_params,
                              LAVA_MHP_COUNT, err, err_size) != 0)
        return NULL;
    lava_sim *s = calloc(1, sizeof *s);
    if (!s) {
        lava_fail(err, err_size, "mesh: out of memory");
        return NULL;
    }
    memcpy(&s->lamp, info->lamp, sizeof s->lamp);
    s->lamp.struct_size = sizeof s->lamp;
    memcpy(s->param, info->params, sizeof s->param);
    /* The narrowest glass, sampled here too: the host's figure is trusted only if smaller. */
    lava_bottle *bot = &s->lamp.bottle;
    double rmin = INFINITY, rmax = 0.0;
    for (int i = 0; i <= 1024; i++) {
        double r = lava_bottle_radius(bot, bot->height * i / 1024.0);
        rmin = fmin(rmin, r);
        rmax = fmax(rmax, r);
    }
    if (isfinite(bot->min_radius) && bot->min_radius > 0.0)
        rmin = fmin(rmin, bot->min_radius);
    bot->min_radius = rmin;
    bot->max_radius = fmax(rmax, bot->max_radius);
    s->bottom_radius = lava_bottle_radius(bot, 0.0);
    if (!(rmin > 4.0 * LAVA_MH_WALL_MARGIN) ||
        !(s->bottom_radius > 4.0 * LAVA_MH_WALL_MARGIN)) {
        lava_fail(err, err_size, "mesh: the glass is too narrow (%g cm at its narrowest)", rmin);
        free(s);
        return NULL;
    }
    s->seed = info->seed;
    lava_prng_seed(&s->rng, info->seed);
    s->forced_blobs = (uint32_t)s->param[LAVA_MHP_BLOB_COUNT];
    s->max_blobs = (uint32_t)s->param[LAVA_MHP_BLOBS];
    if (s->forced_blobs > s->max_blobs)
        s->max_blobs = s->forced_blobs;
    int level = (int)s->param[LAVA_MHP_LEVEL];
    if (lava_mh_template_build(&s->tpl, level) != 0 ||
        lava_mh_pool_alloc(&s->pool, 6 + 2 * level) != 0) {
        lava_fail(err, err_size, "mesh: out of memory for level %d", level);
        mm_destroy(s);
        return NULL;
    }
    for (uint32_t i = 0; i < s->max_blobs; i++)
        if (lava_mh_blob_alloc(&s->blobs[i], &s->tpl) != 0) {
            lava_fail(err, err_size, "mesh: out of memory for %u blobs", s->max_blobs);
            mm_destroy(s);
            return NULL;
        }
    uint32_t nv = s->tpl.vertex_count, pv = s->pool.vertex_count;
    s->fverts = calloc((size_t)s->max_blobs * nv + pv, sizeof *s->fverts);
    s->fmeshes = calloc((size_t)s->max_blobs + 1, sizeof *s->fmeshes);
    s->fpoints = calloc((size_t)s->max_blobs * (nv - 12) + s->pool.top_count, sizeof *s->fpoints);
    s->flines = calloc((size_t)s->max_blobs * 30, sizeof *s->flines);
    s->fboxes = calloc(s->max_blobs, sizeof *s->fboxes);
    s->fnormals = calloc(3 * (size_t)(nv > pv ? nv : pv), sizeof *s->fnormals);
    s->work = calloc(4 * ((size_t)s->tpl.face_count + 1 + nv + LAVA_MH_RING * LAVA_MH_EDGE_BLOCK),
                     sizeof *s->work);
    if (!s->fverts || !s->fmeshes || !s->fpoints || !s->flines || !s->fboxes || !s->fnormals ||
        !s->work) {
        lava_fail(err, err_size, "mesh: out of memory for frame buffers");
        mm_destroy(s);
        return NULL;
    }
    lava_mh_glass_bounds(s);
    s->bulb_sigma = LAVA_MH_BULB_SPREAD * s->bottom_radius;
    s->bulb_reach = LAVA_MH_BULB_REACH * bot->height;
    s->blob_radius_max = LAVA_MH_BLOB_FIT * rmin;
    double fit = 4.0 / 3.0 * LAVA_MH_PI * pow(s->blob_radius_max, 3.0);
    s->blob_volume = fmin(LAVA_MH_BLOB_SHARE * s->lamp.wax_volume, fit);
    lava_mh_derive(s);
    for (int i = 0; i < LAVA_MH_MAX_BLOBS; i++)
        for (int j = 0; j < LAVA_MH_MAX_BLOBS; j++)
            s->touch_time[i][j] = -1e9;
    s->next_id = 2; /* 1 is the pool */
    s->since_birth = LAVA_MH_BIRTH_GAP;
    s->contact_dt = LAVA_MH_H_OUTER;
    mm_place_forced(s);
    return s;
}

lava_mh_blob *lava_mh_spawn(lava_sim *s, const double centre[3], double volume, double temp,
                                int grow)
{
    if (!(volume > 0.0))
        return NULL;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (b->alive)
            continue;
        b->alive = 1;
        b->id = s->next_id++;
        b->state = grow ? LAVA_MH_GROWING : LAVA_MH_FREE;
        b->volume_full = volume;
        b->radius_full = cbrt(volume / s->tpl.unit_volume);
        b->fill = grow ? pow(LAVA_MH_SEED_SCALE, 3.0) : 1.0;
        b->fill_start = b->fill;
        b->progress = 0.0;
        b->rest_time = b->free_time = 0.0;
        b->heat_due = 0.0;
        b->pool_contact = !grow;
        b->pool_touch = b->contact_vertices = 0;
        memcpy(b->anchor, centre, sizeof b->anchor);
        memset(b->push, 0, sizeof b->push);
        lava_mh_blob_place(s, b, centre);
        for (uint32_t k = 0; k < s->tpl.vertex_count; k++)
            b->t[k] = temp;
        lava_mh_blob_heat(s, b, 0.0);
        lava_mh_blob_contain(s, b, 0.0);
        for (int j = 0; j < LAVA_MH_MAX_BLOBS; j++)
            s->touch_time[i][j] = s->touch_time[j][i] = -1e9;
        return b;
    }
    return NULL;
}

/* Is every vertex of b above the pool's surface? */
static int mm_clear_of_pool(const lava_sim *s, const lava_mh_blob *b)
{
    if (b->bmin[1] > s->pool.top_max + LAVA_MH_WALL_MARGIN)
        return 1;
    uint32_t col[4];
    double wt[4];
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++) {
        const double *x = b->p + 3 * i;
        if (x[1] < lava_mh_pool_height(s, x[0], x[2], col, wt) + LAVA_MH_WALL_MARGIN)
            return 0;
    }
    return 1;
}

/* A blob is born when the pool's centre is hot enough, there is room, and wax to spare. */
static void mm_births(lava_sim *s, double dt)
{
    s->since_birth += dt;
    if (s->since_birth < LAVA_MH_BIRTH_GAP || s->param[LAVA_MHP_HEAT] <= 0.0 ||
        s->forced_blobs)
        return;
    uint32_t alive = 0;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        if (s->blobs[i].alive && s->blobs[i].state == LAVA_MH_GROWING)
            return;
        alive += (uint32_t)s->blobs[i].alive;
    }
    if (alive >= s->max_blobs)
        return;
    double tc = lava_mh_pool_centre_temperature(s, 0.3 * s->bottom_radius);
    if (tc < LAVA_MH_BIRTH_T)
        return;
    double volume = s->blob_volume * (0.5 + lava_prng_uniform(&s->rng));
    double fit = 4.0 / 3.0 * LAVA_MH_PI * pow(s->blob_radius_max, 3.0);
    volume = fmin(volume, fit);
    if (s->pool.volume_target - volume < LAVA_MH_POOL_RESERVE * s->lamp.wax_volume)
        return;
    double rho = 0.15 * s->bottom_radius * sqrt(lava_prng_uniform(&s->rng));
    double ang = 2.0 * LAVA_MH_PI * lava_prng_uniform(&s->rng);
    double ax = rho * cos(ang), az = rho * sin(ang), r = cbrt(volume / s->tpl.unit_volume);
    uint32_t col[4];
    double wt[4], hs = lava_mh_pool_height(s, ax, az, col, wt);
    /* Not under a blob that still sits there. */
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        const lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        double dx = b->centre[0] - ax, dz = b->centre[2] - az, rb = lava_mh_blob_radius(s, b);
        if (dx * dx + dz * dz < (rb + r) * (rb + r) && b->bmin[1] < hs + 3.0 * r)
            return;
    }
    double seed_r = r * LAVA_MH_SEED_SCALE;
    double centre[3] = {ax, hs - 0.4 * seed_r, az};
    lava_mh_blob *b = lava_mh_spawn(s, centre, volume, tc, 1);
    if (!b)
        return;
    s->pool.volume_target -= b->fill * b->volume_full;
    s->births++;
    s->since_birth = 0.0;
}

/* Growth, landing and melting of each blob, moving volume between it and the pool. */
static void mm_events(lava_sim *s, double dt)
{
    uint32_t col[4];
    double wt[4];
    const double seed_fill = pow(LAVA_MH_SEED_SCALE, 3.0);
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        double old = b->fill;
        if (b->state == LAVA_MH_GROWING) {
            b->progress = fmin(1.0, b->progress + dt / LAVA_MH_GROW_TIME);
            b->fill = seed_fill + (1.0 - seed_fill) * b->progress;
            s->pool.volume_target -= (b->fill - old) * b->volume_full;
            double r = lava_mh_blob_radius(s, b);
            double hs = lava_mh_pool_height(s, b->anchor[0], b->anchor[2], col, wt);
            b->anchor[1] = hs + r * (-0.4 + 1.6 * b->progress);
            lava_mh_pool_drain(s, b->anchor[0], b->anchor[2], b->radius_full,
                                 LAVA_MH_POOL_DRAIN, dt);
            if (b->progress >= 1.0) {
                b->state = LAVA_MH_FREE;
                b->free_time = 0.0;
            }
        } else if (b->state == LAVA_MH_FREE) {
            b->free_time += dt;
            if (!b->pool_contact && (b->free_time > 3.0 || mm_clear_of_pool(s, b)))
                b->pool_contact = 1;
            double speed = sqrt(b->vmean[0] * b->vmean[0] + b->vmean[1] * b->vmean[1] +
                                b->vmean[2] * b->vmean[2]);
            /* Landed: touching the pool, slow and not lifting off (whatever its heat, so
               nothing can sit on the pool for ever). */
            if (b->pool_contact && b->pool_touch > 0 && speed < LAVA_MH_REST_SPEED &&
                b->vmean[1] < 0.5 * LAVA_MH_REST_SPEED)
                b->rest_time += dt;
            else
                b->rest_time = 0.0;
            if (b->rest_time >= LAVA_MH_REST_TIME && !s->forced_blobs) {
                b->state = LAVA_MH_ABSORBING;
                b->progress = 0.0;
                b->fill_start = b->fill;
                b->pool_contact = 0;
                s->absorptions++;
            }
        } else {
            b->progress = fmin(1.0, b->progress + dt / LAVA_MH_ABSORB_TIME);
            b->fill = b->fill_start * (1.0 - b->progress);
            if (b->fill <= 0.01 * b->fill_start || b->progress >= 1.0) {
                s->pool.volume_target += old * b->volume_full;
                b->alive = 0;
                continue;
            }
            s->pool.volume_target += (old - b->fill) * b->volume_full;
            double r = lava_mh_blob_radius(s, b);
            double hs = lava_mh_pool_height(s, b->centre[0], b->centre[2], col, wt);
            b->anchor[0] = b->centre[0];
            b->anchor[1] = hs + r * (0.9 - 1.4 * b->progress);
            b->anchor[2] = b->centre[2];
        }
        b->pool_touch = 0;
        b->contact_vertices = 0;
    }
    mm_births(s, dt);
}

/* Finds and repairs non-finite state (counted; must never happen). */
static void mm_repair(lava_sim *s)
{
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive || lava_mh_blob_finite(s, b))
            continue;
        s->non_finite_found++;
        double c[3] = {0.0, 0.5 * s->lamp.bottle.height, 0.0};
        if (isfinite(b->centre[0]) && isfinite(b->centre[1]) && isfinite(b->centre[2]))
            memcpy(c, b->centre, sizeof c);
        if (!isfinite(b->fill) || !(b->fill > 0.0))
            b->fill = 1.0;
        lava_mh_blob_place(s, b, c);
        for (uint32_t k = 0; k < s->tpl.vertex_count; k++)
            b->t[k] = lava_mh_liquid_t(s, c[1]);
        lava_mh_blob_heat(s, b, 0.0);
        lava_mh_blob_contain(s, b, 0.0);
    }
    lava_mh_pool *p = &s->pool;
    double sum = p->level + p->volume_target;
    for (uint32_t k = 0; k < p->top_count; k++)
        sum += p->h[k] + p->w[k] + p->t[k];
    if (!isfinite(sum)) {
        s->non_finite_found++;
        double total = s->lamp.wax_volume;
        for (uint32_t i = 0; i < s->max_blobs; i++)
            if (s->blobs[i].alive)
                total -= s->blobs[i].volume_full * s->blobs[i].fill;
        lava_mh_pool_init(s, fmax(total, 0.0));
    }
}

/* One stable chunk of at most 0.1 s. */
static void mm_chunk(lava_sim *s, double dt)
{
    lava_mh_pool_heat(s, dt);
    uint32_t verts = s->pool.top_count;
    /* Heat changes over seconds (the fastest rate, the bulb's, is 0.5/s at heat 1) and is
       solved exactly over any dt, so each blob steps it only every HEAT_EVERY steps, a
       quarter of the blobs each step, or once HEAT_DT is due (long steps). */
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        b->heat_due += dt;
        if ((s->heat_tick + i) % LAVA_MH_HEAT_EVERY == 0 ||
            b->heat_due >= LAVA_MH_HEAT_DT * (1.0 - 1e-9)) {
            lava_mh_blob_heat(s, b, b->heat_due);
            b->heat_due = 0.0;
        }
        verts += s->tpl.vertex_count;
    }
    s->heat_tick++;
    mm_events(s, dt);

    /* Contact passes (collisions, glass, pool) of at most H_OUTER, each with the spring
       substeps the stiffness needs (at least `substeps` per 1/120 s). */
    int outer = (int)ceil(dt / LAVA_MH_H_OUTER - 1e-9);
    outer = outer < 1 ? 1 : outer;
    double ho = dt / outer;
    s->contact_dt = ho;
    double least = ceil(s->param[LAVA_MHP_SUBSTEPS] * ho * 120.0 - 1e-9);
    double want = fmax(ceil(ho / s->stable_h - 1e-9), least);
    double cap = fmin(LAVA_MH_MAX_SUBSTEPS, floor(LAVA_MH_MAX_WORK / verts)) / outer;
    double inner = fmax(1.0, fmin(want, floor(cap)));
    double h = ho / inner;
    s->clamp_share = 1.0;
    if (h > s->stable_h * (1.0 + 1e-9)) {
        /* The work cap leaves a substep too long for these springs: soften them so it is
           stable (said once), rather than let the lamp explode. */
        s->clamp_share = lava_mh_clamp_share(s, h);
        if (!s->warned_clamp) {
            fprintf(stderr, "mesh: a step of %g s would need %.0f substeps; springs softened "
                    "to %.3g of their stiffness to stay stable\n", dt, want * outer,
                    s->clamp_share);
            s->warned_clamp = 1;
        }
    }
    for (int o = 0; o < outer; o++) {
        for (int k = 0; k < (int)inner; k++) {
            for (uint32_t i = 0; i < s->max_blobs; i++)
                if (s->blobs[i].alive) {
                    lava_mh_blob_substep(s, &s->blobs[i], h);
                }
            s->substeps_done++;
        }
        lava_mh_pool_substep(s, ho);
        lava_mh_collide(s);
        for (uint32_t i = 0; i < s->max_blobs; i++)
            if (s->blobs[i].alive)
                lava_mh_blob_contain(s, &s->blobs[i], ho);
    }
    lava_mh_pool_volume_fix(s);
    mm_repair(s);
    s->sim_time += dt;
}

void lava_mh_advance(lava_sim *s, double dt)
{
    if (!s || !(dt > 0.0) || !isfinite(dt))
        return;
    /* The host promises dt <= 0.1; longer steps are split rather than refused. */
    while (dt > 0.0) {
        double chunk = fmin(dt, 0.1);
        mm_chunk(s, chunk);
        dt -= chunk;
    }
}

static void mm_step(lava_sim *s, double dt) { lava_mh_advance(s, dt); }

static int mm_set_param(lava_sim *s, uint32_t index, double value, char *err, size_t err_size)
{
    if (!s)
        return lava_fail(err, err_size, "mesh: no parameter %u", index);
    if (lava_kit_check_set_param("mesh", lava_mh_params, LAVA_MHP_COUNT, index, value, err,
                                 err_size) != 0)
        return -1;
    s->param[index] = value;
    lava_mh_derive(s);
    return 0;
}

/* Unit vertex normals of a mesh: face normals (area-weighted) averaged at each vertex. */
static void mm_normals(double *nrm, const double *p, uint32_t nv, const uint32_t *idx,
                       uint32_t ni, const double fallback_centre[3])
{
    memset(nrm, 0, 3 * (size_t)nv * sizeof *nrm);
    for (uint32_t t = 0; t + 2 < ni; t += 3) {
        const double *a = p + 3 * idx[t], *b = p + 3 * idx[t + 1], *c = p + 3 * idx[t + 2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                       u[0] * v[1] - u[1] * v[0]};
        for (int k = 0; k < 3; k++)
            for (int c3 = 0; c3 < 3; c3++)
                nrm[3 * idx[t + k] + c3] += n[c3];
    }
    for (uint32_t i = 0; i < nv; i++) {
        double *n = nrm + 3 * i, l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (!(l > 1e-30)) {
            for (int k = 0; k < 3; k++)
                n[k] = p[3 * i + k] - fallback_centre[k];
            l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
            if (!(l > 1e-30)) {
                n[0] = 0.0; n[1] = 1.0; n[2] = 0.0;
                l = 1.0;
            }
        }
        n[0] /= l; n[1] /= l; n[2] /= l;
    }
}

static void mm_put_vertex(lava_vertex *o, const double *p, const double *n, double t)
{
    for (int k = 0; k < 3; k++) {
        o->position[k] = (float)p[k];
        o->normal[k] = (float)n[k];
    }
    o->temperature = (float)(t < 0.0 ? 0.0 : t > 1.0 ? 1.0 : t);
}

static void mm_fill_surface(lava_sim *s, const lava_demand *demand, lava_frame *frame)
{
    lava_mh_pool *p = &s->pool;
    lava_mh_pool_mesh(s);
    double centre[3] = {0.0, 0.5 * p->level, 0.0};
    mm_normals(s->fnormals, p->pos, p->vertex_count, p->indices, p->index_count, centre);
    lava_vertex *out = s->fverts;
    uint32_t rim = 6u * (uint32_t)p->rings, rim0 = p->ring_start[p->rings];
    uint32_t bottom = p->vertex_count - rim - 1; /* the bottom disc's centre */
    for (uint32_t k = 0; k < p->vertex_count; k++) {
        double t = k < p->top_count ? p->t[k]
                 : k < bottom       ? p->t[rim0 + (k - p->top_count) % rim]
                 : k == bottom      ? p->t[0]
                                    : p->t[rim0 + (k - bottom - 1)];
        mm_put_vertex(out + k, p->pos + 3 * k, s->fnormals + 3 * k, t);
    }
    uint32_t meshes = 0;
    s->fmeshes[meshes++] = (lava_mesh){out, p->vertex_count, p->indices, p->index_count, 1};
    out += p->vertex_count;
    double y0 = -INFINITY, y1 = INFINITY;
    if (demand && LAVA_KIT_COVERS(demand, lava_demand, visible_y1) &&
        demand->visible_y1 > demand->visible_y0) {
        y0 = demand->visible_y0;
        y1 = demand->visible_y1;
    }
    const lava_mh_template *t = &s->tpl;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive || b->bmax[1] < y0 || b->bmin[1] > y1)
            continue;
        mm_normals(s->fnormals, b->p, t->vertex_count, t->faces, 3 * t->face_count, b->centre);
        for (uint32_t k = 0; k < t->vertex_count; k++)
            mm_put_vertex(out + k, b->p + 3 * k, s->fnormals + 3 * k, b->t[k]);
        s->fmeshes[meshes++] =
            (lava_mesh){out, t->vertex_count, t->faces, 3 * t->face_count, b->id};
        out += t->vertex_count;
    }
    frame->meshes = s->fmeshes;
    frame->mesh_count = meshes;
}

static void mm_fill_diagnostics(lava_sim *s, lava_frame *frame)
{
    const lava_mh_template *t = &s->tpl;
    uint32_t boxes = 0, lines = 0, points = 0;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        lava_diag_box *box = &s->fboxes[boxes++];
        for (int k = 0; k < 3; k++) {
            box->min[k] = (float)b->bmin[k];
            box->max[k] = (float)b->bmax[k];
        }
        /* Yellow; red while the blob touches another. */
        box->rgb[0] = 1.0f; box->rgb[1] = 0.85f; box->rgb[2] = 0.2f;
        if (b->contact_vertices) {
            box->rgb[1] = 0.25f;
            box->rgb[2] = 0.15f;
        }
        for (int e = 0; e < 30; e++) {
            lava_diag_line *l = &s->flines[lines++];
            const double *pa = b->p + 3 * t->ico_edges[e][0], *pb = b->p + 3 * t->ico_edges[e][1];
            for (int k = 0; k < 3; k++) {
                l->a[k] = (float)pa[k];
                l->b[k] = (float)pb[k];
            }
            /* The icosahedron bright, so it stands out of the point cloud. */
            l->rgb[0] = 1.0f;
            l->rgb[1] = 1.0f;
            l->rgb[2] = 1.0f;
        }
        float size = (float)(0.35 * lava_mh_blob_radius(s, b) * t->mean_edge);
        for (uint32_t k = 12; k < t->vertex_count; k++) {
            lava_diag_point *pt = &s->fpoints[points++];
            for (int c = 0; c < 3; c++)
                pt->position[c] = (float)b->p[3 * k + c];
            pt->size = size;
            lava_kit_vertex_rgb(pt->rgb, b->t[k]);
        }
    }
    lava_mh_pool *p = &s->pool;
    lava_mh_pool_mesh(s);
    float psize = (float)(0.3 * s->bottom_radius / p->rings);
    for (uint32_t k = 0; k < p->top_count; k++) {
        lava_diag_point *pt = &s->fpoints[points++];
        for (int c = 0; c < 3; c++)
            pt->position[c] = (float)p->pos[3 * k + c];
        pt->size = psize;
        lava_kit_vertex_rgb(pt->rgb, p->t[k]);
    }
    frame->boxes = s->fboxes;
    frame->box_count = boxes;
    frame->lines = s->flines;
    frame->line_count = lines;
    frame->points = s->fpoints;
    frame->point_count = points;
}

static void mm_fill_frame(lava_sim *s, const lava_demand *demand, lava_frame *frame)
{
    if (!lava_kit_frame_begin(frame) || !s)
        return;
    frame->sim_time = s->sim_time;
    uint32_t wants = lava_kit_wants(demand);
    if (wants & LAVA_WANT_SURFACE)
        mm_fill_surface(s, demand, frame);
    if (wants & LAVA_WANT_DIAGNOSTICS)
        mm_fill_diagnostics(s, frame);
}

/* Is the point outside the glass (strictly, as the stats count it)? */
static int mm_outside(const lava_sim *s, const double *x)
{
    const lava_bottle *b = &s->lamp.bottle;
    if (x[1] < 0.0 || x[1] > b->height)
        return 1;
    double r = lava_bottle_radius(b, x[1]);
    return x[0] * x[0] + x[2] * x[2] > r * r;
}

static void mm_get_stats(lava_sim *s, lava_stats *st)
{
    if (!s || !st || !LAVA_KIT_COVERS(st, lava_stats, non_finite))
        return;
    const lava_mh_template *t = &s->tpl;
    lava_mh_pool *p = &s->pool;
    lava_mh_pool_mesh(s);
    uint64_t outside = 0, bad = 0;
    double vp = p->volume, total = vp, ysum = vp * p->centroid_y, top = -INFINITY;
    double speed_p = 0.0, temp_p = 0.0;
    for (uint32_t k = 0; k < p->top_count; k++) {
        speed_p += fabs(p->w[k]);
        temp_p += p->t[k];
        top = fmax(top, p->h[k]);
    }
    for (uint32_t k = 0; k < p->vertex_count; k++) {
        const double *x = p->pos + 3 * k;
        if (!isfinite(x[0] + x[1] + x[2]))
            bad++;
        else
            outside += (uint64_t)mm_outside(s, x);
    }
    double speed = vp * speed_p / p->top_count, temp = vp * temp_p / p->top_count;
    uint32_t count = 1;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        count++;
        double vb = fmax(lava_mh_volume(t, b->p), 0.0), cy = 0.0, sp = 0.0, tm = 0.0;
        for (uint32_t k = 0; k < t->vertex_count; k++) {
            const double *x = b->p + 3 * k, *v = b->v + 3 * k;
            if (!isfinite(x[0] + x[1] + x[2] + v[0] + v[1] + v[2] + b->t[k])) {
                bad++;
                continue;
            }
            outside += (uint64_t)mm_outside(s, x);
            cy += x[1];
            sp += sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            tm += b->t[k];
            top = fmax(top, x[1]);
        }
        cy /= t->vertex_count;
        total += vb;
        ysum += vb * cy;
        speed += vb * sp / t->vertex_count;
        temp += vb * tm / t->vertex_count;
    }
    st->sim_time = s->sim_time;
    st->blob_count = count;
    st->splits = s->births;
    st->merges = s->absorptions;
    st->collisions = s->collisions;
    st->wax_centre_height = total > 0.0 ? ysum / total : 0.0;
    st->pool_fraction = total > 0.0 ? vp / total : 1.0;
    st->highest_wax = fmin(top, s->lamp.bottle.height);
    st->mean_speed = total > 0.0 ? speed / total : 0.0;
    st->mean_temperature = total > 0.0 ? temp / total : 0.0;
    st->outside_glass = s->outside_found + outside;
    st->non_finite = s->non_finite_found + bad;
    if (LAVA_KIT_COVERS(st, lava_stats, pool_dome)) {
        /* The pool's surface near the axis against near the glass (inner and outer thirds). */
        double centre = 0.0, rim = 0.0;
        uint32_t nc = 0, nr = 0;
        for (uint32_t k = 0; k < p->top_count; k++) {
            if (p->u[k] < 1.0 / 3.0) {
                centre += p->h[k];
                nc++;
            } else if (p->u[k] > 2.0 / 3.0) {
                rim += p->h[k];
                nr++;
            }
        }
        if (nc && nr && isfinite(centre + rim))
            st->pool_dome = centre / nc - rim / nr;
    }
    if (LAVA_KIT_COVERS(st, lava_stats, substeps))
        st->substeps = s->substeps_done;
}

/* --quality: icosphere level and least substeps (docs/BACKENDS.md); the blob count is the
   lamp's, not a fidelity. low, the default level, is the descriptor's defaults (so the unit
   tests test what users run); ultra the benchmark's reference. */
static const lava_preset_value mesh_low[] = {{"level", 2}, {"substeps", 1}};
static const lava_preset_value mesh_medium[] = {{"level", 3}, {"substeps", 1}};
static const lava_preset_value mesh_high[] = {{"level", 3}, {"substeps", 4}};
static const lava_preset_value mesh_ultra[] = {{"level", 3}, {"substeps", 16}};
static const lava_quality_preset mesh_presets[] = {
    LAVA_KIT_PRESET("low", mesh_low), LAVA_KIT_PRESET("medium", mesh_medium),
    LAVA_KIT_PRESET("high", mesh_high), LAVA_KIT_PRESET("ultra", mesh_ultra)};

static const char *const mesh_roles[LAVA_ROLE_COUNT] = {
    [LAVA_ROLE_AMOUNT] = "blobs",
    [LAVA_ROLE_SUBSTEPS] = "substeps",
};

LAVA_EXPORT const lava_backend lava_backend_entry = {
    .abi_major = LAVA_ABI_MAJOR,
    .abi_minor = LAVA_ABI_MINOR,
    .struct_size = sizeof(lava_backend),
    .name = "mesh",
    .description = "3D deformable icosphere blobs with rippling surfaces, born from and "
                   "melting back into a heightfield pool",
    .params = lava_mh_params,
    .param_count = LAVA_MHP_COUNT,
    .create = mm_create,
    .step = mm_step,
    .fill_frame = mm_fill_frame,
    .set_param = mm_set_param,
    .destroy = mm_destroy,
    .get_stats = mm_get_stats,
    .presets = mesh_presets,
    .preset_count = sizeof mesh_presets / sizeof mesh_presets[0],
    /* The benchmark's pick: within 10% of ultra at a twentieth of its cost. */
    .default_quality = "low",
    .role_keys = mesh_roles,
    .role_count = LAVA_ROLE_COUNT,
};
