/* Particle backend: the exported descriptor and its lifecycle (create with a cold, relaxed pool,
   step, set_param, fill_frame with one metaball group per blob, stats, destroy). */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const lava_param_desc lava_pt_params[LAVA_PTP_COUNT] = {
    [LAVA_PTP_PARTICLES] = {"particles",
        "wax particles (more: finer blobs, more CPU; cost grows linearly)",
        LAVA_PARAM_INT, 1, 20000, 1500, 0},
    [LAVA_PTP_BOND_STRENGTH] = {"bond_strength",
        "cohesion B, cm^2/s^2: a bond pulls B/h*(0.283 cm/h)^0.4*((r/L)^-2-(r/L)^-4) per unit "
        "mass, h = spacing",
        LAVA_PARAM_FLOAT, 0, 1e6, 200, 1},
    [LAVA_PTP_BOND_LENGTH] = {"bond_length",
        "bond rest length L, in relaxed spacings (1 = the wax fills its own volume at rest)",
        LAVA_PARAM_FLOAT, 0.5, 2.0, 1.0, 1},
    [LAVA_PTP_SPLIT_DISTANCE] = {"split_distance",
        "split distance D, in bond lengths: a blob splits where no chain of closer pairs joins it",
        LAVA_PARAM_FLOAT, 0, 1e6, 1.3, 1},
    [LAVA_PTP_HEAT] = {"heat",
        "bulb heating scale (1 = 1.5/s towards full heat at the bulb's focus, at 25 W)",
        LAVA_PARAM_FLOAT, 0, 1e6, 1.0, 1},
    [LAVA_PTP_COOLING] = {"cooling",
        "rate at which exposed wax cools towards the liquid's temperature, 1/s",
        LAVA_PARAM_FLOAT, 0, 1000, 0.2, 1},
    [LAVA_PTP_SUBSTEPS] = {"substeps",
        "least physics substeps per step (more are taken when the bond stiffness needs them)",
        LAVA_PARAM_INT, 1, 1000, 1, 1},
    [LAVA_PTP_START_SPREAD] = {"start_spread",
        "how far the cold pool starts spread out: 1 = relaxed, 0 = every particle at its centre "
        "(a stress test)",
        LAVA_PARAM_FLOAT, 0, 1, 1, 0},
    [LAVA_PTP_SURFACE_TENSION] = {"surface_tension",
        "how hard a free blob is drawn to a drop's shape, 1/s^2 (0: its bonds alone keep "
        "whatever shape a split left)",
        LAVA_PARAM_FLOAT, 0, 1e4, 30, 1},
};

static void destroy(lava_sim *s)
{
    if (!s)
        return;
    float **f[] = {&s->x, &s->y, &s->z, &s->vx, &s->vy, &s->vz, &s->t, &s->spare_f,
                   &s->x0, &s->y0, &s->z0, &s->blob_vy, &s->blob_age, &s->blob_age_spare};
    for (size_t k = 0; k < sizeof f / sizeof f[0]; k++)
        free(*f[k]);
    uint32_t **u[] = {&s->blob, &s->blob_id, &s->blob_size, &s->comp, &s->tmp_a, &s->tmp_b,
                      &s->tmp_c, &s->tmp_d, &s->contacts, &s->pair_list, &s->spare_u, &s->nbr_start, &s->nbr};
    for (size_t k = 0; k < sizeof u / sizeof u[0]; k++)
        free(*u[k]);
    free(s->body);
    free(s->acc);
    free(s->blob_grounded);
    free(s->pair_table);
    free(s->prev_pairs);
    free(s->cur_pairs);
    free(s->mem_pairs);
    free(s->prev_time);
    free(s->mem_time);
    free(s->tension_sums);
    free(s->tension_pull);
    free(s->balls);
    free(s->groups);
    free(s->points);
    free(s->lines);
    lava_pt_grid_free(&s->grid);
    lava_pt_blobs_free(&s->uf);
    free(s);
}

static int alloc_all(lava_sim *s)
{
    size_t n = s->n;
    float **f[] = {&s->x, &s->y, &s->z, &s->vx, &s->vy, &s->vz, &s->t, &s->spare_f,
                   &s->x0, &s->y0, &s->z0, &s->blob_vy, &s->blob_age, &s->blob_age_spare};
    for (size_t k = 0; k < sizeof f / sizeof f[0]; k++)
        if (!(*f[k] = calloc(n, sizeof(float))))
            return -1;
    uint32_t **u[] = {&s->blob, &s->blob_id, &s->blob_size, &s->comp, &s->spare_u};
    for (size_t k = 0; k < sizeof u / sizeof u[0]; k++)
        if (!(*u[k] = calloc(n, sizeof(uint32_t))))
            return -1;
    uint32_t **w[] = {&s->tmp_a, &s->tmp_b, &s->tmp_c, &s->tmp_d};
    for (size_t k = 0; k < sizeof w / sizeof w[0]; k++)
        if (!(*w[k] = calloc(3 * n + 2, sizeof(uint32_t))))
            return -1;
    if (!(s->nbr_start = calloc(n + 1, sizeof *s->nbr_start)) ||
        !(s->body = calloc(n + 1, sizeof *s->body)) || !(s->acc = calloc(n + 1, sizeof *s->acc)) ||
        !(s->blob_grounded = calloc(n, 1)) ||
        !(s->pair_table = calloc(LAVA_PT_CONTACT_SET, sizeof *s->pair_table)) ||
        !(s->pair_list = calloc(LAVA_PT_CONTACT_SET, sizeof *s->pair_list)) ||
        !(s->prev_pairs = calloc(LAVA_PT_CONTACT_SET, sizeof *s->prev_pairs)) ||
        !(s->cur_pairs = calloc(LAVA_PT_CONTACT_SET, sizeof *s->cur_pairs)) ||
        !(s->mem_pairs = calloc(LAVA_PT_CONTACT_SET, sizeof *s->mem_pairs)) ||
        !(s->prev_time = calloc(LAVA_PT_CONTACT_SET, sizeof *s->prev_time)) ||
        !(s->mem_time = calloc(LAVA_PT_CONTACT_SET, sizeof *s->mem_time)))
        return -1;
    if (lava_pt_blobs_reserve(&s->uf, s->n) != 0)
        return -1;
    return 0;
}

typedef struct site { double x, z, key; } site;

static int cmp_site(const void *a, const void *b)
{
    const site *p = a, *q = b;
    if (p->key != q->key) return p->key < q->key ? -1 : 1;
    if (p->x != q->x) return p->x < q->x ? -1 : 1;
    if (p->z != q->z) return p->z < q->z ? -1 : 1;
    return 0;
}

/* The cold pool: an fcc lattice at its relaxed spacing, filled layer by layer from the
   bottom, each layer from the axis outwards (so the top layer bulges in the middle), with a
   seeded jitter of 1% of a spacing. Returns 0, -1 if out of memory, 1 if the glass is more
   than a thousand spacings wide. */
static int place_pool(lava_sim *s)
{
    const lava_bottle *b = &s->lamp.bottle;
    double a = s->lattice_ratio * s->bond_length, cube = a * sqrt(2.0);
    double span = ceil(b->max_radius / cube) + 1.0;
    if (!(span < 1000.0))
        return 1; /* a lattice layer would have millions of sites: refuse */
    int m = (int)span;
    size_t cap = (size_t)(2 * m + 1) * (size_t)(2 * m + 1) * 2;
    site *sites = malloc(cap * sizeof *sites);
    if (!sites)
        return -1;
    uint32_t placed = 0;
    for (int layer = 0; placed < s->n; layer++) {
        double y = s->radius + layer * 0.5 * cube;
        if (y > b->height - s->radius)
            break;
        double R = lava_bottle_radius(b, y) - s->radius;
        size_t count = 0;
        for (int i = -m; i <= m; i++)
            for (int k = -m; k <= m; k++)
                for (int q = 0; q < 2; q++) {
                    /* Layers alternate between the two square sub-lattices of fcc. */
                    double ox = (layer & 1) ? (q ? 0.0 : 0.5) : (q ? 0.5 : 0.0);
                    double x = (i + ox) * cube, z = (k + (q ? 0.5 : 0.0)) * cube;
                    double rho2 = x * x + z * z;
                    if (R >= 0.0 && rho2 <= R * R)
                        sites[count++] = (site){x, z, rho2};
                }
        qsort(sites, count, sizeof *sites, cmp_site);
        for (size_t k = 0; k < count && placed < s->n; k++, placed++) {
            s->x[placed] = (float)sites[k].x;
            s->y[placed] = (float)y;
            s->z[placed] = (float)sites[k].z;
        }
    }
    free(sites);
    /* A glass too narrow for the lattice: the rest go up the axis and relax from there. */
    for (uint32_t i = placed; i < s->n; i++) {
        s->x[i] = s->z[i] = 0.0f;
        s->y[i] = (float)(b->height * (i + 0.5) / s->n);
    }
    for (uint32_t i = 0; i < s->n; i++) {
        s->x[i] += (float)((lava_prng_uniform(&s->rng) - 0.5) * 0.01 * a);
        s->y[i] += (float)((lava_prng_uniform(&s->rng) - 0.5) * 0.01 * a);
        s->z[i] += (float)((lava_prng_uniform(&s->rng) - 0.5) * 0.01 * a);
    }
    /* start_spread < 1 draws the pool towards its centre (0: all at one point). */
    double spread = s->param[LAVA_PTP_START_SPREAD];
    if (spread < 1.0) {
        double c[3] = {0.0, 0.0, 0.0};
        for (uint32_t i = 0; i < s->n; i++) {
            c[0] += s->x[i];
            c[1] += s->y[i];
            c[2] += s->z[i];
        }
        for (int k = 0; k < 3; k++)
            c[k] /= s->n;
        for (uint32_t i = 0; i < s->n; i++) {
            s->x[i] = (float)(c[0] + spread * (s->x[i] - c[0]));
            s->y[i] = (float)(c[1] + spread * (s->y[i] - c[1]));
            s->z[i] = (float)(c[2] + spread * (s->z[i] - c[2]));
        }
    }
    for (uint32_t i = 0; i < s->n; i++)
        lava_pt_contain(s, i);
    return 0;
}

static lava_sim *create(const lava_create_info *info, char *err, size_t err_size)
{
    const unsigned lamp_checks = LAVA_KIT_LAMP_MAX_RADIUS | LAVA_KIT_LAMP_WAX_VOLUME;
    if (lava_kit_check_create(info, "particles", lamp_checks, lava_pt_params, LAVA_PTP_COUNT, err,
                              err_size) != 0)
        return NULL;
    lava_sim *s = calloc(1, sizeof *s);
    if (!s) {
        lava_fail(err, err_size, "particles: out of memory");
        return NULL;
    }
    lava_kit_copy_lamp(&s->lamp, info->lamp);
    memcpy(s->param, info->params, sizeof s->param);
    s->n = (uint32_t)s->param[LAVA_PTP_PARTICLES];
    s->seed = info->seed;
    lava_prng_seed(&s->rng, info->seed);
    if (alloc_all(s) != 0) {
        lava_fail(err, err_size, "particles: out of memory for %u particles", s->n);
        destroy(s);
        return NULL;
    }
    lava_pt_derive(s);
    int placed = lava_pt_grid_lay(s, fmax(s->cutoff, s->contact) + s->skin) != 0 ? -1
                 : place_pool(s);
    if (placed == 0 && lava_pt_blob_pass(s, 0) != 0)
        placed = -1;
    if (placed != 0) {
        if (placed > 0)
            lava_fail(err, err_size, "particles: a glass %g cm wide is too wide for %u "
                      "particles of %g cm (more wax or more particles)",
                      2.0 * s->lamp.bottle.max_radius, s->n, s->spacing);
        else
            lava_fail(err, err_size, "particles: out of memory for %u particles", s->n);
        destroy(s);
        return NULL;
    }
    return s;
}

static void step(lava_sim *s, double dt)
{
    if (s)
        lava_pt_advance(s, dt);
}

static int set_param(lava_sim *s, uint32_t index, double value, char *err, size_t err_size)
{
    if (lava_kit_check_set_param(s, "particles", lava_pt_params, LAVA_PTP_COUNT, index, value,
                                 err, err_size) != 0)
        return -1;
    const lava_param_desc *d = &lava_pt_params[index];
    double old = s->param[index];
    s->param[index] = value;
    lava_pt_derive(s);
    if (lava_pt_grid_lay(s, fmax(s->cutoff, s->contact) + s->skin) != 0) {
        s->param[index] = old;
        lava_pt_derive(s);
        lava_pt_grid_lay(s, fmax(s->cutoff, s->contact) + s->skin);
        return lava_fail(err, err_size, "particles: out of memory for %s = %g", d->key, value);
    }
    return 0;
}

/* Grows a frame buffer to `count` elements once; later frames reuse it. */
static int ensure(void **buf, size_t count, size_t size)
{
    if (*buf)
        return 0;
    *buf = malloc(count * size);
    return *buf ? 0 : -1;
}

static void fill_surface(lava_sim *s, lava_frame *frame)
{
    if (ensure((void **)&s->balls, s->n, sizeof *s->balls) != 0 ||
        ensure((void **)&s->groups, s->n, sizeof *s->groups) != 0)
        return;
    uint32_t *start = s->tmp_a, count = s->blob_count;
    lava_kit_group_balls(start, s->blob, s->n, s->blob_id, count, s->balls, s->groups);
    float support = (float)(LAVA_PT_BALL_SUPPORT * s->spacing);
    for (uint32_t i = 0; i < s->n; i++)
        s->balls[start[s->blob[i]]++] = (lava_ball){s->x[i], s->y[i], s->z[i], support, s->t[i]};
    frame->groups = s->groups;
    frame->group_count = count;
}

static void fill_diagnostics(lava_sim *s, lava_frame *frame)
{
    if (ensure((void **)&s->points, s->n, sizeof *s->points) != 0)
        return;
    for (uint32_t i = 0; i < s->n; i++) {
        float t = s->t[i];
        s->points[i] = (lava_diag_point){{s->x[i], s->y[i], s->z[i]}, (float)s->radius, {0}};
        lava_kit_point_rgb(s->points[i].rgb, t);
    }
    frame->points = s->points;
    frame->point_count = s->n;

    /* Bonds: same-blob pairs inside the cutoff, from a fresh cell list. */
    s->line_cap = LAVA_PT_LINES_PER_PARTICLE * s->n;
    if (ensure((void **)&s->lines, s->line_cap, sizeof *s->lines) != 0)
        return;
    lava_pt_grid *g = &s->grid;
    lava_pt_grid_build(g, s->x, s->y, s->z, s->n, NULL);
    float cut2 = (float)(s->cutoff * s->cutoff);
    uint32_t lines = 0;
    for (uint32_t c = 0; c < g->cells && lines < s->line_cap; c++) {
        int cx = (int)(c % (uint32_t)g->dim[0]), cy = (int)(c / (uint32_t)g->dim[0] % (uint32_t)g->dim[1]);
        int cz = (int)(c / ((uint32_t)g->dim[0] * (uint32_t)g->dim[1]));
        for (uint32_t p = g->start[c]; p < g->start[c + 1]; p++) {
            uint32_t i = g->order[p];
            for (int dz = -1; dz <= 1; dz++)
            for (int dy = -1; dy <= 1; dy++)
            for (int dx = -1; dx <= 1; dx++) {
                int nx = cx + dx, ny = cy + dy, nz = cz + dz;
                if (nx < 0 || ny < 0 || nz < 0 || nx >= g->dim[0] || ny >= g->dim[1] || nz >= g->dim[2])
                    continue;
                uint32_t nc = lava_pt_grid_index(g, nx, ny, nz);
                for (uint32_t q = g->start[nc]; q < g->start[nc + 1] && lines < s->line_cap; q++) {
                    uint32_t j = g->order[q];
                    if (j <= i || s->blob[i] != s->blob[j])
                        continue;
                    float dxf = s->x[j] - s->x[i], dyf = s->y[j] - s->y[i], dzf = s->z[j] - s->z[i];
                    if (dxf * dxf + dyf * dyf + dzf * dzf >= cut2)
                        continue;
                    float t = 0.5f * (s->t[i] + s->t[j]);
                    lava_diag_line *l = &s->lines[lines++];
                    *l = (lava_diag_line){{s->x[i], s->y[i], s->z[i]},
                                          {s->x[j], s->y[j], s->z[j]}, {0}};
                    lava_kit_bond_rgb(l->rgb, t);
                }
            }
        }
    }
    frame->lines = s->lines;
    frame->line_count = lines;
}

static void fill_frame(lava_sim *s, const lava_demand *demand, lava_frame *frame)
{
    if (!lava_kit_frame_begin(frame) || !s)
        return;
    frame->sim_time = s->sim_time;
    uint32_t wants = lava_kit_wants(demand);
    if (wants & LAVA_WANT_SURFACE)
        fill_surface(s, frame);
    if (wants & LAVA_WANT_DIAGNOSTICS)
        fill_diagnostics(s, frame);
}

static void get_stats(lava_sim *s, lava_stats *st)
{
    if (!s || !st || !LAVA_KIT_COVERS(st, lava_stats, non_finite))
        return;
    const lava_bottle *b = &s->lamp.bottle;
    lava_kit_tally t = lava_kit_tally_begin();
    uint8_t *grounded = (uint8_t *)s->tmp_c; /* scratch, blob_count bytes */
    memset(grounded, 0, s->blob_count);
    double ground = s->radius + 0.25 * s->spacing;
    for (uint32_t i = 0; i < s->n; i++) {
        double x = s->x[i], y = s->y[i], z = s->z[i];
        double v = sqrt((double)s->vx[i] * s->vx[i] + (double)s->vy[i] * s->vy[i] +
                        (double)s->vz[i] * s->vz[i]);
        if (!isfinite(x) || !isfinite(y) || !isfinite(z) || !isfinite(v) || !isfinite(s->t[i])) {
            t.bad++;
            continue;
        }
        double r = lava_bottle_radius(b, y);
        if (y < 0.0 || y > b->height || x * x + z * z > r * r)
            t.outside++;
        t.sum_y += y;
        if (y + s->radius > t.top)
            t.top = y + s->radius;
        t.speed += v;
        t.temp += s->t[i];
        if (y < ground)
            grounded[s->blob[i]] = 1;
    }
    uint32_t pool_blob = lava_kit_pool_blob(grounded, s->blob_size, s->blob_count, &t.pool);
    /* The pool's dome: its highest particle near the axis against its highest near the
       glass (inner and outer thirds of the radius at that height). */
    for (uint32_t i = 0; i < s->n && pool_blob != UINT32_MAX; i++) {
        if (s->blob[i] != pool_blob || !isfinite(s->x[i] + s->y[i] + s->z[i]))
            continue;
        double y = s->y[i], r = lava_bottle_radius(b, y);
        double rho = sqrt((double)s->x[i] * s->x[i] + (double)s->z[i] * s->z[i]);
        if (rho < r / 3.0 && y > t.centre_top)
            t.centre_top = y;
        else if (rho > 2.0 * r / 3.0 && y > t.rim_top)
            t.rim_top = y;
    }
    lava_kit_stats_counters(st, s->sim_time, s->blob_count, s->splits, s->merges, s->collisions,
                            s->outside_found + t.outside, s->non_finite_found + t.bad,
                            s->substeps_done);
    lava_kit_stats_means(st, &t, s->n, b->height);
    lava_kit_report_stages(&s->profile, lava_pt_stage_names, LAVA_PT_STAGE_COUNT, st);
}

/* --quality: particle count, least substeps and the surface grid (docs/BACKENDS.md). medium
   is the descriptor's defaults; ultra is the benchmark's reference: the most particles (the
   statistics depend on the count) and the finest grid, and 3 least substeps, one more than
   the stability bound takes at that count (the trajectories barely depend on the step, and
   4 cost 1.2x as much, too long for the bench's 600 s long run). */
static const lava_preset_value particles_low[] = {
    {"particles", 500}, {"substeps", 1}, {"grid_cell", 0.5}};
static const lava_preset_value particles_medium[] = {
    {"particles", 1500}, {"substeps", 1}, {"grid_cell", 0}};
static const lava_preset_value particles_high[] = {
    {"particles", 4000}, {"substeps", 2}, {"grid_cell", 0}};
static const lava_preset_value particles_ultra[] = {
    {"particles", 10000}, {"substeps", 3}, {"grid_cell", 0.1}};
static const lava_quality_preset particles_presets[] = {
    LAVA_KIT_PRESET("low", particles_low), LAVA_KIT_PRESET("medium", particles_medium),
    LAVA_KIT_PRESET("high", particles_high), LAVA_KIT_PRESET("ultra", particles_ultra)};

static const char *const particles_roles[LAVA_ROLE_COUNT] = {
    [LAVA_ROLE_AMOUNT] = "particles",
    [LAVA_ROLE_SUBSTEPS] = "substeps",
    [LAVA_ROLE_BOND_STRENGTH] = "bond_strength",
    [LAVA_ROLE_SPLIT_DISTANCE] = "split_distance",
};

LAVA_EXPORT const lava_backend lava_backend_entry = {
    .abi_major = LAVA_ABI_MAJOR,
    .abi_minor = LAVA_ABI_MINOR,
    .struct_size = sizeof(lava_backend),
    .name = "particles",
    .description = "3D wax particles with bonds, grouped into blobs that split and merge "
                   "(the reference)",
    .params = lava_pt_params,
    .param_count = LAVA_PTP_COUNT,
    .create = create,
    .step = step,
    .fill_frame = fill_frame,
    .set_param = set_param,
    .destroy = destroy,
    .get_stats = get_stats,
    .presets = particles_presets,
    .preset_count = sizeof particles_presets / sizeof particles_presets[0],
    /* Since only the surface part of the exposure is scaled by the spacing, medium's blob
       count and heights are close to ultra's, but its blobs still move faster than finer
       wax's, so no level below ultra is within 10% yet (docs/BENCHMARKS.md); medium is the
       cheapest level whose lamp has the look. */
    .default_quality = "medium",
    .role_keys = particles_roles,
    .role_count = LAVA_ROLE_COUNT,
};
