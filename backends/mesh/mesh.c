/* Mesh backend: the exported descriptor, its parameters and presets, and its lifecycle: create
   (a cold, flat pool), set_param, stats, destroy. */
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
    lava_kit_copy_lamp(&s->lamp, info->lamp);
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
    s->birth_volume = 0.0;
    s->contact_dt = LAVA_MH_H_OUTER;
    mm_place_forced(s);
    return s;
}

static int mm_set_param(lava_sim *s, uint32_t index, double value, char *err, size_t err_size)
{
    if (lava_kit_check_set_param(s, "mesh", lava_mh_params, LAVA_MHP_COUNT, index, value, err,
                                 err_size) != 0)
        return -1;
    s->param[index] = value;
    lava_mh_derive(s);
    return 0;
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
    lava_kit_stats_counters(st, s->sim_time, count, s->births, s->absorptions, s->collisions,
                            s->outside_found + outside, s->non_finite_found + bad,
                            s->substeps_done);
    st->wax_centre_height = total > 0.0 ? ysum / total : 0.0;
    st->pool_fraction = total > 0.0 ? vp / total : 1.0;
    st->highest_wax = fmin(top, s->lamp.bottle.height);
    st->mean_speed = total > 0.0 ? speed / total : 0.0;
    st->mean_temperature = total > 0.0 ? temp / total : 0.0;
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
    lava_kit_report_stages(&s->profile, lava_mh_stage_names, LAVA_MH_STAGE_COUNT, st);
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
    .step = lava_mh_advance,
    .fill_frame = lava_mh_fill_frame,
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
