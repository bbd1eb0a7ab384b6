/* box2d backend: loading through the host's loader and parameters, the blob logic it shares
   with this test, rise and sink, containment, the lamp's phenomena, determinism, extremes. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lavalamp/backend.h"
#include "params.h"
#include "plugin.h"
#include "theme.h"
#include "../backends/box2d/blobs.h"

#define SO_PATH LAVA_TEST_BUILD_DIR "/backends/box2d.so"
#define HOST_DT (1.0 / 120.0)
#define MAX_PARAMS 32

static void *handle;
static const lava_backend *be;

/* ---- Helpers ----------------------------------------------------------------------------- */

static int setup(void **state)
{
    (void)state;
    handle = dlopen(SO_PATH, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        fprintf(stderr, "dlopen %s: %s\n", SO_PATH, dlerror());
        return -1;
    }
    be = (const lava_backend *)dlsym(handle, LAVA_BACKEND_SYMBOL);
    return be ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    if (handle)
        dlclose(handle);
    return 0;
}

static int param(const char *key)
{
    for (uint32_t i = 0; i < be->param_count; i++)
        if (strcmp(be->params[i].key, key) == 0)
            return (int)i;
    fail_msg("box2d has no parameter '%s'", key);
    return -1;
}

static void defaults(double *p)
{
    for (uint32_t i = 0; i < be->param_count; i++)
        p[i] = be->params[i].def;
}

/* The brief's test lamp: a 28 cm bottle widest low down, 10% wax, a 25 W bulb. */
static lava_lamp test_lamp(void)
{
    lava_lamp lamp;
    memset(&lamp, 0, sizeof lamp);
    lamp.struct_size = sizeof lamp;
    lamp.room_temperature = LAVA_KIT_ROOM_REFERENCE;
    lava_bottle *b = &lamp.bottle;
    b->height = 28.0;
    b->degree = 3;
    b->coeff[0] = 5.0;
    b->coeff[1] = 4.0;
    b->coeff[2] = -10.0;
    b->coeff[3] = 3.5;
    b->min_radius = 1e9;
    b->max_radius = 0.0;
    for (int k = 0; k <= 256; k++) {
        double r = lava_bottle_radius(b, b->height * k / 256.0);
        b->min_radius = fmin(b->min_radius, r);
        b->max_radius = fmax(b->max_radius, r);
    }
    lamp.wax_fraction = 0.1;
    lamp.wax_volume = lamp.wax_fraction * lava_bottle_volume(b);
    lamp.bulb_power = 25.0;
    return lamp;
}

/* The default theme's lamp, read the way the program reads it. */
static lava_lamp astro_lamp(void)
{
    static lava_theme theme;
    char err[1024];
    if (lava_theme_load(LAVA_SOURCE_DIR "/themes/astro.cfg", &theme, err, sizeof err, NULL,
                        NULL) != 0)
        fail_msg("astro theme: %s", err);
    lava_lamp lamp;
    lava_theme_lamp(&theme, &lamp);
    return lamp;
}

static lava_sim *make(const lava_lamp *lamp, const double *p, uint64_t seed)
{
    lava_create_info info = {sizeof info, lamp, p, seed};
    char err[512];
    lava_sim *s = be->create(&info, err, sizeof err);
    if (!s)
        fail_msg("create failed: %s", err);
    return s;
}

static lava_stats stats_of(lava_sim *s)
{
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    be->get_stats(s, &st);
    return st;
}

static void run(lava_sim *s, double seconds, double dt)
{
    long steps = (long)(seconds / dt + 0.5);
    for (long k = 0; k < steps; k++)
        be->step(s, dt);
}

static lava_frame frame_of(lava_sim *s, uint32_t wants)
{
    lava_demand d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.wants = wants;
    d.viewport_width = 600;
    d.viewport_height = 900;
    d.bottle_pixels = 600;
    d.visible_y1 = 28.0;
    d.frame_budget = 1.0 / 30.0;
    lava_frame f;
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    be->fill_frame(s, &d, &f);
    return f;
}

/* Every ball finite and inside the section; returns how many are not. */
static uint32_t balls_outside(const lava_frame *f, const lava_lamp *lamp)
{
    uint32_t bad = 0;
    for (uint32_t g = 0; g < f->group_count; g++)
        for (uint32_t k = 0; k < f->groups[g].ball_count; k++) {
            const lava_ball *b = &f->groups[g].balls[k];
            double r = lava_bottle_radius(&lamp->bottle, b->y);
            if (!isfinite(b->x) || !isfinite(b->y) || b->z != 0.0f || b->y < 0.0 ||
                b->y > lamp->bottle.height || fabs(b->x) > r || !(b->temperature >= 0.0f) ||
                b->temperature > 1.0f)
                bad++;
        }
    return bad;
}

/* Sanity of a snapshot for n bodies in a glass of height h. */
static void expect_sane(const lava_stats *st, uint32_t n, double h, const char *what)
{
    if (st->non_finite != 0 || st->outside_glass != 0 || st->blob_count < 1 ||
        st->blob_count > n || !(st->pool_fraction >= 0.0 && st->pool_fraction <= 1.0) ||
        !(st->mean_temperature >= 0.0 && st->mean_temperature <= 1.0) ||
        !(st->highest_wax >= 0.0 && st->highest_wax <= h) ||
        !(st->wax_centre_height >= 0.0 && st->wax_centre_height <= h) ||
        !isfinite(st->mean_speed))
        fail_msg("%s: non_finite %llu outside %llu blobs %u pool %g T %g top %g centre %g "
                 "speed %g", what, (unsigned long long)st->non_finite,
                 (unsigned long long)st->outside_glass, st->blob_count, st->pool_fraction,
                 st->mean_temperature, st->highest_wax, st->wax_centre_height, st->mean_speed);
}

/* ---- Loading through the host ------------------------------------------------------------ */

static void test_loads_through_loader(void **state)
{
    (void)state;
    lava_plugin plugin;
    char err[8192];
    assert_int_equal(lava_plugin_open(SO_PATH, &plugin, err, sizeof err), 0);
    const lava_backend *b = &plugin.backend;
    assert_string_equal(b->name, "box2d");
    assert_non_null(b->set_param);
    assert_non_null(b->get_stats);
    /* Self-described parameters: defaults inside their ranges, help with a unit or scale,
       and none of the host's own (time scale, surface grid, iso level). */
    for (uint32_t i = 0; i < b->param_count; i++) {
        const lava_param_desc *d = &b->params[i];
        assert_true(d->min <= d->def && d->def <= d->max);
        assert_true(strlen(d->help) > 10);
        assert_true(strcmp(d->key, "time_scale") && strcmp(d->key, "grid_cell") &&
                    strcmp(d->key, "iso_threshold"));
        for (uint32_t j = 0; j < i; j++)
            assert_true(strcmp(d->key, b->params[j].key) != 0);
    }
    const char *knobs[] = {"bodies", "cohesion", "split_distance", "heat", "cooling",
                           "velocity_iterations", "position_iterations", "step_rate"};
    for (size_t k = 0; k < sizeof knobs / sizeof knobs[0]; k++)
        assert_true(lava_params_index(b->params, b->param_count, knobs[k]) >= 0);

    /* A --set-style setting reaches create. */
    lava_setting set;
    memset(&set, 0, sizeof set);
    snprintf(set.key, sizeof set.key, "bodies");
    snprintf(set.value, sizeof set.value, "60");
    snprintf(set.origin, sizeof set.origin, "--set bodies=60");
    lava_param_values values;
    assert_int_equal(lava_params_resolve(b, NULL, &set, 1, &values, err, sizeof err, NULL,
                                         NULL), 0);
    int bodies = lava_params_index(b->params, b->param_count, "bodies");
    assert_true(values.backend[bodies] == 60.0);
    lava_lamp lamp = test_lamp();
    lava_create_info info = {sizeof info, &lamp, values.backend, 7};
    lava_sim *s = b->create(&info, err, sizeof err);
    assert_non_null(s);
    for (int k = 0; k < 120; k++)
        b->step(s, HOST_DT);
    lava_demand d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.wants = LAVA_WANT_SURFACE;
    lava_frame f;
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    b->fill_frame(s, &d, &f);
    uint32_t balls = 0;
    for (uint32_t g = 0; g < f.group_count; g++)
        balls += f.groups[g].ball_count;
    assert_int_equal(balls, 60);
    b->destroy(s);

    /* Out of range: the host refuses it, naming the option and the range. */
    snprintf(set.value, sizeof set.value, "5000");
    snprintf(set.origin, sizeof set.origin, "--set bodies=5000");
    assert_int_equal(lava_params_resolve(b, NULL, &set, 1, &values, err, sizeof err, NULL,
                                         NULL), -2);
    if (!strstr(err, "--set bodies=5000") || !strstr(err, "1000"))
        fail_msg("message '%s' lacks the option or the range", err);
    lava_plugin_close(&plugin);
}

static void test_create_refusals(void **state)
{
    (void)state;
    double p[MAX_PARAMS];
    defaults(p);
    char err[512];
    lava_lamp lamp = test_lamp();
    lamp.bottle.height = 0.0;
    lava_create_info info = {sizeof info, &lamp, p, 1};
    assert_null(be->create(&info, err, sizeof err));
    assert_non_null(strstr(err, "height"));
    lamp = test_lamp();
    lamp.wax_fraction = 0.0;
    assert_null(be->create(&info, err, sizeof err));
    assert_non_null(strstr(err, "wax_fraction"));
    lamp = test_lamp();
    p[param("bodies")] = 2.5;
    assert_null(be->create(&info, err, sizeof err));
    assert_non_null(strstr(err, "bodies"));
    defaults(p);
    p[param("cohesion")] = -1.0;
    assert_null(be->create(&info, err, sizeof err));
    assert_non_null(strstr(err, "cohesion"));
    /* A glass shut from top to bottom holds nothing. */
    defaults(p);
    lamp.bottle.degree = 0;
    lamp.bottle.coeff[0] = 0.0;
    assert_null(be->create(&info, err, sizeof err));
    assert_non_null(strstr(err, "box2d"));
    /* Live and fixed parameters. */
    lamp = test_lamp();
    lava_sim *s = make(&lamp, p, 1);
    assert_int_equal(be->set_param(s, (uint32_t)param("bodies"), 10, err, sizeof err), -1);
    assert_non_null(strstr(err, "fixed"));
    assert_int_equal(be->set_param(s, (uint32_t)param("heat"), 2.0, err, sizeof err), 0);
    assert_int_equal(be->set_param(s, 999, 1.0, err, sizeof err), -1);
    be->destroy(s);
}

/* ---- Bonds and components (the code the backend runs, from its header) -------------------- */

static void test_stretched_bond_splits_blob(void **state)
{
    (void)state;
    /* Two triangles joined through a chain: 0-1-2 triangle, 2-3 bridge, 3-4-5 triangle and a
       tail 5-6. The bridge is stretched to 2 rest lengths; the rest sit at rest. */
    const double rest = 1.0, split = 1.6;
    uint32_t all[][2] = {{0, 1}, {1, 2}, {0, 2}, {2, 3}, {3, 4}, {4, 5}, {3, 5}, {5, 6}};
    double length[] = {1.0, 1.0, 1.0, 2.0, 1.0, 0.96, 1.0, 1.59};
    uint32_t kept[16], count = 0;
    for (uint32_t k = 0; k < 8; k++)
        if (!lava_b2_bond_breaks(length[k], rest, split)) {
            kept[2 * count] = all[k][0];
            kept[2 * count + 1] = all[k][1];
            count++;
        }
    assert_int_equal(count, 7);
    assert_true(lava_b2_bond_breaks(NAN, rest, split));
    assert_true(lava_b2_bond_breaks(1.6000001, rest, split));
    assert_false(lava_b2_bond_breaks(1.6, rest, split));

    uint32_t parent[7], comp[7];
    uint32_t n = lava_b2_components(7, kept, count, parent, comp);
    assert_int_equal(n, 2);
    uint32_t expect[7] = {0, 0, 0, 1, 1, 1, 1};
    assert_memory_equal(comp, expect, sizeof expect);

    /* Bookkeeping: the blob (id 5) split once; its larger piece keeps the id. */
    uint32_t old_blob[7] = {0}, old_id[1] = {5}, new_id[7], next = 9, block[8 * 7 + 1];
    uint64_t splits = 0, merges = 0;
    lava_b2_relabel_scratch sc;
    lava_b2_relabel_bind(&sc, block, 7);
    lava_b2_relabel(7, old_blob, old_id, 1, comp, n, new_id, &next, &splits, &merges, &sc);
    assert_int_equal(splits, 1);
    assert_int_equal(merges, 0);
    assert_int_equal(new_id[1], 5); /* {3,4,5,6} is the larger piece */
    assert_int_equal(new_id[0], 9);
    assert_int_equal(next, 10);

    /* Merging back: a bond between the pieces joins them into one blob of the larger id,
       counted once; a pair naming no node is ignored. */
    uint32_t again[18];
    memcpy(again, kept, sizeof kept[0] * 2 * count);
    again[2 * count] = 1;
    again[2 * count + 1] = 4;
    again[2 * count + 2] = 3;
    again[2 * count + 3] = 99;
    uint32_t comp2[7];
    assert_int_equal(lava_b2_components(7, again, count + 2, parent, comp2), 1);
    uint32_t blob_now[7], ids_now[2] = {new_id[0], new_id[1]}, merged_id[7];
    memcpy(blob_now, comp, sizeof comp);
    splits = merges = 0;
    lava_b2_relabel(7, blob_now, ids_now, 2, comp2, 1, merged_id, &next, &splits, &merges, &sc);
    assert_int_equal(merges, 1);
    assert_int_equal(splits, 0);
    assert_int_equal(merged_id[0], 5);

    /* Five isolated nodes: five components numbered in order. */
    assert_int_equal(lava_b2_components(5, NULL, 0, parent, comp), 5);
    for (uint32_t i = 0; i < 5; i++)
        assert_int_equal(comp[i], i);
}

/* ---- Physics ------------------------------------------------------------------------------- */

static void test_hot_rises_cold_sinks(void **state)
{
    (void)state;
    lava_lamp lamp = test_lamp();
    double p[MAX_PARAMS];
    defaults(p);
    const double H = lamp.bottle.height;

    /* It starts cold, as one pool on the bottom. */
    lava_sim *s = make(&lamp, p, 3);
    lava_stats st0 = stats_of(s);
    assert_int_equal(st0.blob_count, 1);
    assert_true(st0.pool_fraction == 1.0);
    assert_true(st0.mean_temperature == 0.0);
    assert_true(st0.highest_wax < 0.2 * H);

    /* With the bulb off the wax stays cold and pooled. */
    double off[MAX_PARAMS];
    memcpy(off, p, sizeof off);
    off[param("heat")] = 0.0;
    lava_sim *cold = make(&lamp, off, 3);
    run(cold, 60.0, HOST_DT);
    lava_stats sc = stats_of(cold);
    expect_sane(&sc, (uint32_t)p[param("bodies")], H, "bulb off");
    assert_true(sc.highest_wax < st0.highest_wax + 0.5);
    assert_true(sc.mean_temperature < 0.25);
    be->destroy(cold);

    /* With it on, warmed wax rises high up the glass, and it is the warm wax that rises:
       following each blob clear of the pool from one half second to the next (while it
       keeps its bodies), those rising faster than 1 cm/s are warmer than the temperature at
       which wax floats (0.4) and those sinking faster than that are colder. */
    enum { IDS = 4096 };
    static double last_y[IDS], last_t[IDS];
    static uint32_t last_n[IDS];
    memset(last_n, 0, sizeof last_n);
    double peak = 0.0, rise_t = 0.0, rise_n = 0.0, sink_t = 0.0, sink_n = 0.0;
    for (int q = 1; q <= 2 * 150; q++) {
        run(s, 0.5, HOST_DT);
        peak = fmax(peak, stats_of(s).highest_wax);
        lava_frame f = frame_of(s, LAVA_WANT_SURFACE);
        static uint32_t seen_n[IDS];
        memset(seen_n, 0, sizeof seen_n);
        for (uint32_t g = 0; g < f.group_count; g++) {
            const lava_metaball_group *G = &f.groups[g];
            double y = 0.0, temp = 0.0, low = H;
            for (uint32_t k = 0; k < G->ball_count; k++) {
                y += G->balls[k].y;
                temp += G->balls[k].temperature;
                low = fmin(low, G->balls[k].y);
            }
            y /= G->ball_count;
            temp /= G->ball_count;
            if (G->blob_id >= IDS || low < 2.0)
                continue;
            if (last_n[G->blob_id] == G->ball_count) {
                double v = (y - last_y[G->blob_id]) / 0.5;
                if (v > 1.0) {
                    rise_t += G->ball_count * 0.5 * (temp + last_t[G->blob_id]);
                    rise_n += G->ball_count;
                } else if (v < -1.0) {
                    sink_t += G->ball_count * 0.5 * (temp + last_t[G->blob_id]);
                    sink_n += G->ball_count;
                }
            }
            seen_n[G->blob_id] = G->ball_count;
            last_y[G->blob_id] = y;
            last_t[G->blob_id] = temp;
        }
        memcpy(last_n, seen_n, sizeof last_n);
    }
    if (peak < 0.7 * H)
        fail_msg("warm wax reached only %.1f cm of %.1f in 150 s", peak, H);
    assert_true(rise_n > 0.0 && sink_n > 0.0);
    rise_t /= rise_n;
    sink_t /= sink_n;
    lava_stats hot = stats_of(s);
    print_message("rising wax at T %.2f (%.0f body-samples), sinking wax at T %.2f (%.0f)\n",
                  rise_t, rise_n, sink_t, sink_n);
    assert_true(rise_t > 0.4 && sink_t < 0.4);
    assert_true(rise_t > sink_t + 0.05);
    assert_true(hot.mean_temperature > st0.mean_temperature + 0.1);

    /* ...and once the bulb is switched off it cools and sinks back to the bottom. */
    char err[256];
    assert_int_equal(be->set_param(s, (uint32_t)param("heat"), 0.0, err, sizeof err), 0);
    run(s, 150.0, HOST_DT);
    lava_stats after = stats_of(s);
    expect_sane(&after, (uint32_t)p[param("bodies")], H, "bulb switched off");
    print_message("hot: centre %.2f top %.2f T %.2f; off: centre %.2f top %.2f T %.2f\n",
                  hot.wax_centre_height, hot.highest_wax, hot.mean_temperature,
                  after.wax_centre_height, after.highest_wax, after.mean_temperature);
    assert_true(after.mean_temperature < 0.25);
    assert_true(after.highest_wax < 0.3 * H);
    assert_true(after.wax_centre_height < 2.0 * st0.wax_centre_height);
    be->destroy(s);
}

/* Height and temperature of a blob at one moment. */
typedef struct seen { uint32_t id; double y, t; } seen;

static void test_astro_phenomena_and_containment(void **state)
{
    (void)state;
    lava_lamp lamp = astro_lamp();
    double p[MAX_PARAMS];
    defaults(p);
    const double H = lamp.bottle.height;
    const uint32_t n = (uint32_t)p[param("bodies")];
    lava_sim *s = make(&lamp, p, 1);

    /* Per blob id: its highest mean height and the temperature there. */
    enum { IDS = 4096 };
    static double top_y[IDS], top_t[IDS];
    for (int i = 0; i < IDS; i++)
        top_y[i] = -1.0;
    int sank = 0, mid_contacts = 0;
    double first_high = -1.0, touch = 0.0;
    uint64_t merges_after_sinking = 0;
    lava_stats st;
    for (int q = 1; q <= 300 * 4; q++) {
        run(s, 0.25, HOST_DT);
        st = stats_of(s);
        expect_sane(&st, n, H, "astro");
        lava_frame f = frame_of(s, LAVA_WANT_SURFACE);
        assert_true(f.flags & LAVA_FRAME_PLANAR);
        uint32_t outside = balls_outside(&f, &lamp);
        if (outside)
            fail_msg("%u balls outside the glass at %.2f s", outside, st.sim_time);
        if (first_high < 0.0 && st.highest_wax > 0.7 * H)
            first_high = st.sim_time;
        if (touch == 0.0 && f.group_count > 0)
            touch = 1.05 * 2.0 * f.groups[0].balls[0].radius / LAVA_B2_BALL_SUPPORT;
        /* Blobs that touch well above the pool stay two blobs: frames show them as two
           groups while in contact. */
        for (uint32_t a = 0; a < f.group_count; a++) {
            const lava_metaball_group *A = &f.groups[a];
            double ya = 0.0, ta = 0.0, lo_a = H;
            for (uint32_t k = 0; k < A->ball_count; k++) {
                ya += A->balls[k].y;
                ta += A->balls[k].temperature;
                lo_a = fmin(lo_a, A->balls[k].y);
            }
            ya /= A->ball_count;
            ta /= A->ball_count;
            if (A->blob_id < IDS) {
                if (ya > top_y[A->blob_id]) {
                    top_y[A->blob_id] = ya;
                    top_t[A->blob_id] = ta;
                }
                /* Cooling and sinking: a blob that was high up is now low, and colder. */
                if (top_y[A->blob_id] > 0.6 * H && ya < 0.3 * H && ta < top_t[A->blob_id])
                    sank++;
            }
            for (uint32_t b = a + 1; b < f.group_count && lo_a > 0.3 * H; b++) {
                const lava_metaball_group *B = &f.groups[b];
                int close = 0, high = 1;
                for (uint32_t k = 0; k < B->ball_count && high; k++)
                    high = B->balls[k].y > 0.3 * H;
                for (uint32_t i = 0; i < A->ball_count && high && !close; i++)
                    for (uint32_t k = 0; k < B->ball_count && !close; k++) {
                        double dx = A->balls[i].x - B->balls[k].x;
                        double dy = A->balls[i].y - B->balls[k].y;
                        close = dx * dx + dy * dy < touch * touch;
                    }
                mid_contacts += close;
            }
        }
        if (sank && !merges_after_sinking)
            merges_after_sinking = st.merges;
    }
    print_message("astro 300 s: first high %.1f s, splits %llu merges %llu collisions %llu, "
                  "mid-bottle contact frames %d, sinking frames %d, blobs %u\n", first_high,
                  (unsigned long long)st.splits, (unsigned long long)st.merges,
                  (unsigned long long)st.collisions, mid_contacts, sank, st.blob_count);
    /* Warm-up: it starts as a cold pool, so the first wax is high up only after a while. */
    assert_true(first_high > 10.0);
    assert_true(first_high < 120.0);
    assert_true(st.splits >= 10);
    assert_true(st.collisions >= 10);
    assert_true(mid_contacts > 0);
    assert_true(sank > 0);
    /* Blobs that came down join the pool again. */
    assert_true(st.merges > merges_after_sinking || st.merges >= 10);
    assert_true(st.merges <= st.splits);
    assert_int_equal(st.outside_glass, 0);
    assert_int_equal(st.non_finite, 0);
    be->destroy(s);
}

static void test_determinism(void **state)
{
    (void)state;
    lava_lamp lamp = test_lamp();
    double p[MAX_PARAMS];
    defaults(p);
    lava_sim *a = make(&lamp, p, 42), *b = make(&lamp, p, 42), *c = make(&lamp, p, 43);
    run(a, 40.0, HOST_DT);
    run(b, 40.0, HOST_DT);
    run(c, 40.0, HOST_DT);
    lava_stats sa = stats_of(a), sb = stats_of(b);
    /* Everything but the stage times, which are wall clock, not physics. */
    assert_memory_equal(&sa, &sb, offsetof(lava_stats, stage_count));
    assert_int_equal(sa.stage_count, sb.stage_count);
    assert_true(sa.stage_count > 0 && sa.stage_count <= LAVA_STATS_MAX_STAGES);
    for (uint32_t k = 0; k < sa.stage_count; k++) {
        assert_string_equal(sa.stages[k].name, sb.stages[k].name);
        assert_true(sa.stages[k].seconds >= 0.0);
    }
    lava_frame fa = frame_of(a, LAVA_WANT_SURFACE | LAVA_WANT_DIAGNOSTICS);
    lava_frame fb = frame_of(b, LAVA_WANT_SURFACE | LAVA_WANT_DIAGNOSTICS);
    lava_frame fc = frame_of(c, LAVA_WANT_SURFACE);
    assert_int_equal(fa.group_count, fb.group_count);
    for (uint32_t g = 0; g < fa.group_count; g++) {
        assert_int_equal(fa.groups[g].blob_id, fb.groups[g].blob_id);
        assert_int_equal(fa.groups[g].ball_count, fb.groups[g].ball_count);
        assert_memory_equal(fa.groups[g].balls, fb.groups[g].balls,
                            fa.groups[g].ball_count * sizeof(lava_ball));
    }
    assert_int_equal(fa.line_count, fb.line_count);
    assert_memory_equal(fa.lines, fb.lines, fa.line_count * sizeof(lava_diag_line));
    /* Another seed is another lamp. */
    int same = fa.group_count == fc.group_count;
    for (uint32_t g = 0; same && g < fa.group_count; g++)
        same = fa.groups[g].ball_count == fc.groups[g].ball_count &&
               memcmp(fa.groups[g].balls, fc.groups[g].balls,
                      fa.groups[g].ball_count * sizeof(lava_ball)) == 0;
    assert_false(same);
    be->destroy(a);
    be->destroy(b);
    be->destroy(c);
}

static void test_frames(void **state)
{
    (void)state;
    lava_lamp lamp = test_lamp();
    double p[MAX_PARAMS];
    defaults(p);
    const uint32_t n = (uint32_t)p[param("bodies")];
    lava_sim *s = make(&lamp, p, 5);
    run(s, 40.0, HOST_DT);

    lava_frame none = frame_of(s, 0);
    assert_int_equal(none.group_count + none.point_count + none.line_count + none.mesh_count +
                     none.box_count, 0);
    assert_null(none.groups);
    assert_true(fabs(none.sim_time - 40.0) < 1e-6);

    lava_frame f = frame_of(s, LAVA_WANT_SURFACE);
    assert_true(f.flags & LAVA_FRAME_PLANAR);
    assert_int_equal(f.point_count + f.line_count, 0);
    lava_stats st = stats_of(s);
    assert_int_equal(f.group_count, st.blob_count);
    uint32_t balls = 0;
    float radius = f.groups[0].balls[0].radius;
    for (uint32_t g = 0; g < f.group_count; g++) {
        assert_true(f.groups[g].ball_count > 0);
        for (uint32_t h = 0; h < g; h++)
            assert_true(f.groups[g].blob_id != f.groups[h].blob_id);
        for (uint32_t k = 0; k < f.groups[g].ball_count; k++)
            assert_true(f.groups[g].balls[k].radius == radius);
        balls += f.groups[g].ball_count;
    }
    assert_int_equal(balls, n);
    assert_int_equal(balls_outside(&f, &lamp), 0);

    lava_frame d = frame_of(s, LAVA_WANT_DIAGNOSTICS);
    assert_int_equal(d.group_count, 0);
    assert_int_equal(d.point_count, n);
    assert_true(d.line_count > 0);
    assert_true(d.line_count <= 3 * n);
    /* Points are bodies (size = radius), redder the hotter. */
    assert_true(fabsf(d.points[0].size * (float)LAVA_B2_BALL_SUPPORT - radius) < 1e-4f * radius);
    const lava_diag_point *cold = &d.points[0], *hot = &d.points[0];
    for (uint32_t i = 0; i < d.point_count; i++) {
        assert_true(d.points[i].position[2] == 0.0f);
        if (d.points[i].rgb[0] < cold->rgb[0]) cold = &d.points[i];
        if (d.points[i].rgb[0] > hot->rgb[0]) hot = &d.points[i];
    }
    assert_true(hot->rgb[0] > cold->rgb[0]);
    assert_true(hot->rgb[2] < cold->rgb[2]);

    /* The frame's arrays are the backend's own, kept between frames: no allocation per frame. */
    const lava_ball *first = f.groups[0].balls;
    const lava_metaball_group *groups = f.groups;
    run(s, 5.0, HOST_DT);
    lava_frame g = frame_of(s, LAVA_WANT_SURFACE);
    assert_ptr_equal(g.groups, groups);
    assert_ptr_equal(g.groups[0].balls, first);
    be->destroy(s);
}

/* One extreme setting: runs `seconds` in steps of dt and checks every second of it. */
static void extreme(const char *what, const lava_lamp *lamp, const char *key, double value,
                    double dt, double seconds)
{
    double p[MAX_PARAMS];
    defaults(p);
    if (key)
        p[param(key)] = value;
    lava_sim *s = make(lamp, p, 11);
    uint32_t n = (uint32_t)p[param("bodies")];
    double t = 0.0;
    while (t < seconds - 1e-9) {
        double chunk = fmin(1.0, seconds - t);
        run(s, chunk, dt);
        t += chunk;
        lava_stats st = stats_of(s);
        expect_sane(&st, n, lamp->bottle.height, what);
        lava_frame f = frame_of(s, LAVA_WANT_SURFACE | LAVA_WANT_DIAGNOSTICS);
        if (balls_outside(&f, lamp))
            fail_msg("%s: balls outside the glass", what);
    }
    be->destroy(s);
}

static void test_extremes(void **state)
{
    (void)state;
    lava_lamp lamp = test_lamp();
    const double max_bodies = be->params[param("bodies")].max;
    extreme("dt 1e-6", &lamp, NULL, 0, 1e-6, 0.01);
    extreme("dt 0.1", &lamp, NULL, 0, 0.1, 60.0);
    extreme("1 body", &lamp, "bodies", 1, HOST_DT, 40.0);
    extreme("2 bodies", &lamp, "bodies", 2, 0.1, 40.0);
    extreme("most bodies", &lamp, "bodies", max_bodies, 0.1, 1.0);
    extreme("cohesion 0", &lamp, "cohesion", 0, 0.1, 40.0);
    extreme("cohesion max", &lamp, "cohesion", be->params[param("cohesion")].max, 0.1, 40.0);
    extreme("heat 0", &lamp, "heat", 0, 0.1, 20.0);
    extreme("heat max", &lamp, "heat", be->params[param("heat")].max, 0.1, 40.0);
    extreme("cooling max", &lamp, "cooling", be->params[param("cooling")].max, 0.1, 20.0);
    extreme("split at rest", &lamp, "split_distance", 1.0, 0.1, 20.0);
    extreme("never split", &lamp, "split_distance", 100.0, 0.1, 40.0);
    extreme("slowest step", &lamp, "step_rate", be->params[param("step_rate")].min, 0.1, 40.0);
    extreme("fastest step", &lamp, "step_rate", be->params[param("step_rate")].max, 0.1, 1.0);
    extreme("one iteration", &lamp, "velocity_iterations", 1, 0.1, 40.0);
    extreme("bounciest", &lamp, "restitution", 1.0, 0.1, 40.0);

    /* A glass that almost pinches shut half way up, and a hot bulb under it. */
    lava_lamp pinched = test_lamp();
    lava_bottle *b = &pinched.bottle;
    b->degree = 2;
    b->coeff[0] = 4.0;
    b->coeff[1] = -15.8;
    b->coeff[2] = 15.8; /* r(0.5) = 0.05 cm */
    b->min_radius = 0.05;
    b->max_radius = 4.0;
    pinched.bulb_power = 200.0;
    extreme("pinched glass", &pinched, NULL, 0, 0.1, 40.0);
    /* A thimble: too small for the default bodies at their natural size. */
    lava_lamp tiny = test_lamp();
    tiny.bottle.height = 0.5;
    tiny.bottle.degree = 0;
    tiny.bottle.coeff[0] = 0.2;
    tiny.bottle.min_radius = tiny.bottle.max_radius = 0.2;
    tiny.wax_fraction = 0.5;
    extreme("thimble", &tiny, NULL, 0, 0.1, 5.0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_loads_through_loader),
        cmocka_unit_test(test_create_refusals),
        cmocka_unit_test(test_stretched_bond_splits_blob),
        cmocka_unit_test(test_hot_rises_cold_sinks),
        cmocka_unit_test(test_astro_phenomena_and_containment),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_frames),
        cmocka_unit_test(test_extremes),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
