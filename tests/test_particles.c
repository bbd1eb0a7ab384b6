/* Particles backend: the elastic collision, the union-find splitter on built configurations,
   determinism, containment, the extremes, warm-up, frames and stats, loaded as the plugin. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dlfcn.h>
#include <malloc.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "lavalamp/backend.h"
#include "session.h"
#include "shape.h"
#include "surface.h"
/* The internals: the collision is header-only; the splitter and its cell list are compiled
   into this test; sim.h lets the tests look inside (and stage configurations). */
#include "../backends/particles/collide.h"
#include "../backends/particles/sim.h"
#include "../backends/particles/grid.c"
#include "../backends/particles/blobs.c"

#define PLUGIN LAVA_TEST_BUILD_DIR "/backends/particles.so"

static void *handle;
static const lava_backend *be;

static const lava_backend *backend(void)
{
    if (!be) {
        handle = dlopen(PLUGIN, RTLD_NOW | RTLD_LOCAL);
        if (!handle)
            fail_msg("dlopen %s: %s", PLUGIN, dlerror());
        be = dlsym(handle, LAVA_BACKEND_SYMBOL);
        if (!be)
            fail_msg("%s has no %s", PLUGIN, LAVA_BACKEND_SYMBOL);
    }
    return be;
}

/* A cylinder-ish glass 28 cm high, a little wider low down, narrower at the top. */
static lava_lamp test_lamp(void)
{
    lava_lamp lamp;
    memset(&lamp, 0, sizeof lamp);
    lamp.struct_size = sizeof lamp;
    lamp.room_temperature = LAVA_KIT_ROOM_REFERENCE;
    lamp.bottle.height = 28.0;
    lamp.bottle.degree = 2;
    lamp.bottle.coeff[0] = 4.5;
    lamp.bottle.coeff[1] = 1.0;
    lamp.bottle.coeff[2] = -2.5;
    lamp.bottle.min_radius = 3.0;
    lamp.bottle.max_radius = 4.6;
    double volume = 0.0;
    for (int i = 0; i < 1000; i++) {
        double r = lava_bottle_radius(&lamp.bottle, (i + 0.5) * 0.028);
        volume += M_PI * r * r * 0.028;
    }
    lamp.wax_fraction = 0.1;
    lamp.wax_volume = 0.1 * volume;
    lamp.bulb_power = 25.0;
    return lamp;
}

static int param_index(const char *key)
{
    const lava_backend *b = backend();
    for (uint32_t i = 0; i < b->param_count; i++)
        if (strcmp(b->params[i].key, key) == 0)
            return (int)i;
    fail_msg("no parameter %s", key);
    return -1;
}

typedef struct setup { double params[LAVA_PTP_COUNT]; lava_lamp lamp; uint64_t seed; } setup;

static setup defaults(void)
{
    setup u;
    const lava_backend *b = backend();
    for (uint32_t i = 0; i < b->param_count; i++)
        u.params[i] = b->params[i].def;
    u.lamp = test_lamp();
    u.seed = 1;
    return u;
}

static void set(setup *u, const char *key, double v) { u->params[param_index(key)] = v; }

static lava_sim *make(const setup *u)
{
    lava_create_info ci = {sizeof ci, &u->lamp, u->params, u->seed};
    char err[256];
    lava_sim *s = backend()->create(&ci, err, sizeof err);
    if (!s)
        fail_msg("create failed: %s", err);
    return s;
}

static lava_stats stats_of(lava_sim *s)
{
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    backend()->get_stats(s, &st);
    return st;
}

/* Every particle strictly inside the glass and finite, by looking at the state itself. */
static void assert_sane(lava_sim *s, const char *what)
{
    const lava_bottle *b = &s->lamp.bottle;
    for (uint32_t i = 0; i < s->n; i++) {
        double x = s->x[i], y = s->y[i], z = s->z[i];
        if (!isfinite(x) || !isfinite(y) || !isfinite(z) || !isfinite(s->vx[i]) ||
            !isfinite(s->vy[i]) || !isfinite(s->vz[i]) || !isfinite(s->t[i]))
            fail_msg("%s: particle %u is not finite", what, i);
        double r = lava_bottle_radius(b, y);
        if (y < 0.0 || y > b->height || x * x + z * z >= r * r)
            fail_msg("%s: particle %u at (%g, %g, %g) is outside the glass (r = %g)", what, i,
                     x, y, z, r);
        if (s->t[i] < 0.0f || s->t[i] > 1.0f)
            fail_msg("%s: particle %u has temperature %g", what, i, s->t[i]);
    }
    lava_stats st = stats_of(s);
    if (st.outside_glass || st.non_finite)
        fail_msg("%s: stats report %llu outside, %llu non-finite", what,
                 (unsigned long long)st.outside_glass, (unsigned long long)st.non_finite);
    if (!isfinite(st.mean_speed) || !isfinite(st.wax_centre_height) ||
        !isfinite(st.mean_temperature) || !isfinite(st.highest_wax))
        fail_msg("%s: stats not finite", what);
}

/* ---- Descriptor and creation ---------------------------------------------------------------- */

static void test_descriptor(void **state)
{
    (void)state;
    const lava_backend *b = backend();
    assert_int_equal(b->abi_major, LAVA_ABI_MAJOR);
    assert_int_equal(b->struct_size, sizeof(lava_backend));
    assert_string_equal(b->name, "particles");
    assert_int_equal(b->param_count, LAVA_PTP_COUNT);
    const char *keys[] = {"particles", "bond_strength", "bond_length", "split_distance", "heat",
                          "cooling", "substeps", "start_spread", "surface_tension"};
    for (uint32_t i = 0; i < b->param_count; i++) {
        const lava_param_desc *p = &b->params[i];
        assert_string_equal(p->key, keys[i]);
        assert_true(p->min <= p->def && p->def <= p->max);
        assert_non_null(p->help);
        if (p->type == LAVA_PARAM_INT)
            assert_true(p->def == floor(p->def));
    }
    assert_false(b->params[param_index("particles")].live);
    assert_true(b->params[param_index("bond_strength")].live);
    assert_non_null(b->set_param);
    assert_non_null(b->get_stats);
    /* The symbol the host looks for is the only one exported. */
    void *other = dlsym(handle, "lava_pt_advance");
    assert_null(other);
}

static void test_create_refuses_bad_input(void **state)
{
    (void)state;
    char err[256];
    setup u = defaults();
    lava_create_info ci = {sizeof ci, &u.lamp, u.params, 1};
    u.lamp.bottle.height = 0.0;
    assert_null(backend()->create(&ci, err, sizeof err));
    assert_non_null(strstr(err, "height"));
    u = defaults();
    u.lamp.bottle.coeff[1] = NAN;
    assert_null(backend()->create(&ci, err, sizeof err));
    assert_non_null(strstr(err, "coefficient"));
    u = defaults();
    u.lamp.wax_volume = 0.0;
    assert_null(backend()->create(&ci, err, sizeof err));
    assert_non_null(strstr(err, "wax_volume"));
    u = defaults();
    set(&u, "particles", 0.5);
    assert_null(backend()->create(&ci, err, sizeof err));
    assert_non_null(strstr(err, "particles"));
    u = defaults();
    set(&u, "heat", -1.0);
    assert_null(backend()->create(&ci, err, sizeof err));
    assert_non_null(strstr(err, "heat"));
    assert_null(backend()->create(NULL, err, sizeof err));
    /* A glass thousands of spacings wide is refused with a reason, not filled for minutes. */
    u = defaults();
    u.lamp.bottle.degree = 0;
    u.lamp.bottle.coeff[0] = u.lamp.bottle.max_radius = u.lamp.bottle.min_radius = 5000.0;
    u.lamp.wax_volume = 1.0;
    assert_null(backend()->create(&ci, err, sizeof err));
    assert_non_null(strstr(err, "too wide"));
}

static void test_cold_relaxed_pool(void **state)
{
    (void)state;
    setup u = defaults();
    lava_sim *s = make(&u);
    assert_sane(s, "create");
    lava_stats st = stats_of(s);
    assert_int_equal(st.blob_count, 1);
    assert_true(st.pool_fraction == 1.0);
    assert_true(st.mean_temperature == 0.0);
    assert_int_equal(st.splits, 0);
    /* The pool fills the bottom: its top is about where the wax volume spread over the
       bottom would reach (a bulge allowed), nowhere near the middle of the glass. */
    double depth = u.lamp.wax_volume / (M_PI * 4.5 * 4.5);
    assert_true(st.highest_wax > 0.7 * depth && st.highest_wax < 2.0 * depth + 1.0);
    /* Relaxed: a second of settling barely moves it. */
    double before = st.wax_centre_height;
    for (int k = 0; k < 60; k++)
        backend()->step(s, 1.0 / 60.0);
    st = stats_of(s);
    assert_true(fabs(st.wax_centre_height - before) < 0.1 * depth);
    assert_true(st.mean_speed < 0.5);
    backend()->destroy(s);
}

/* ---- The collision ------------------------------------------------------------------------ */

static double urand(uint64_t *x) { return (double)(lava_prng_splitmix(x) >> 11) * 0x1.0p-53; }

static void test_collision_conserves(void **state)
{
    (void)state;
    uint64_t seed = 42;
    int bounced = 0;
    for (int trial = 0; trial < 10000; trial++) {
        double m1 = 0.01 + 10.0 * urand(&seed), m2 = 0.01 + 10.0 * urand(&seed);
        double n[3] = {urand(&seed) - 0.5, urand(&seed) - 0.5, urand(&seed) - 0.5};
        double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (len < 1e-3)
            continue;
        double v1[3], v2[3], p0[3], e0 = 0.0;
        for (int k = 0; k < 3; k++) {
            n[k] /= len;
            v1[k] = 20.0 * (urand(&seed) - 0.5);
            v2[k] = 20.0 * (urand(&seed) - 0.5);
            p0[k] = m1 * v1[k] + m2 * v2[k];
        }
        for (int k = 0; k < 3; k++)
            e0 += 0.5 * m1 * v1[k] * v1[k] + 0.5 * m2 * v2[k] * v2[k];
        double approach = (v1[0] - v2[0]) * n[0] + (v1[1] - v2[1]) * n[1] + (v1[2] - v2[2]) * n[2];
        double w1[3] = {v1[0], v1[1], v1[2]}, w2[3] = {v2[0], v2[1], v2[2]};
        int b = lava_pt_collide_impulse(m1, m2, n, w1, w2);
        assert_int_equal(b, approach > 0.0);
        if (!b) {
            assert_memory_equal(w1, v1, sizeof v1);
            assert_memory_equal(w2, v2, sizeof v2);
            continue;
        }
        bounced++;
        double e1 = 0.0, pscale = 0.0;
        for (int k = 0; k < 3; k++) {
            double p1 = m1 * w1[k] + m2 * w2[k];
            pscale += fabs(m1 * v1[k]) + fabs(m2 * v2[k]);
            assert_true(fabs(p1 - p0[k]) <= 1e-9 * (pscale + 1e-300));
            e1 += 0.5 * m1 * w1[k] * w1[k] + 0.5 * m2 * w2[k] * w2[k];
        }
        if (fabs(e1 - e0) > 1e-9 * e0)
            fail_msg("energy %.17g -> %.17g", e0, e1);
        /* Afterwards they separate along n at the speed they approached with. */
        double after = (w1[0] - w2[0]) * n[0] + (w1[1] - w2[1]) * n[1] + (w1[2] - w2[2]) * n[2];
        assert_true(fabs(after + approach) <= 1e-9 * fabs(approach));
    }
    assert_true(bounced > 3000);
}

static void test_separation(void **state)
{
    (void)state;
    double a[3] = {0.0, 0.0, 0.0}, b[3] = {0.3, 0.0, 0.0};
    double ov = lava_pt_collide_separate(1.0, 3.0, 1.0, a, b, 0, 1);
    assert_true(fabs(ov - 0.7) < 1e-12);
    assert_true(fabs((b[0] - a[0]) - 1.0) < 1e-12);
    assert_true(fabs((1.0 * a[0] + 3.0 * b[0]) / 4.0 - 0.225) < 1e-12); /* mass centre kept */
    /* Coincident: pushed apart deterministically, to the contact distance. */
    double c[3] = {1, 1, 1}, d[3] = {1, 1, 1}, e[3] = {1, 1, 1}, f[3] = {1, 1, 1};
    lava_pt_collide_separate(1.0, 1.0, 0.5, c, d, 3, 7);
    lava_pt_collide_separate(1.0, 1.0, 0.5, e, f, 3, 7);
    double r = sqrt((d[0] - c[0]) * (d[0] - c[0]) + (d[1] - c[1]) * (d[1] - c[1]) +
                    (d[2] - c[2]) * (d[2] - c[2]));
    assert_true(fabs(r - 0.5) < 1e-12);
    assert_memory_equal(c, e, sizeof c);
    /* Apart already: untouched. */
    double g[3] = {0, 0, 0}, h[3] = {0, 2, 0};
    assert_true(lava_pt_collide_separate(1.0, 1.0, 1.0, g, h, 0, 1) == 0.0);
    assert_true(h[1] == 2.0);
}

/* ---- The splitter ------------------------------------------------------------------------- */

typedef struct config { float x[512], y[512], z[512]; uint32_t label[512], comp[512]; uint32_t n; } config;

static uint32_t components(config *c, double d)
{
    lava_pt_blobs b;
    memset(&b, 0, sizeof b);
    assert_int_equal(lava_pt_blobs_reserve(&b, c->n), 0);
    lava_pt_blobs_reset(&b, c->n);
    assert_int_equal(lava_pt_blobs_connect(&b, c->x, c->y, c->z, c->label, c->n, d), 0);
    uint32_t count = lava_pt_blobs_components(&b, c->n, c->comp);
    lava_pt_blobs_free(&b);
    return count;
}

/* The same by brute force: O(n^2) pairs, repeated relaxation of minimum labels. */
static uint32_t components_brute(const config *c, double d, uint32_t *comp)
{
    for (uint32_t i = 0; i < c->n; i++)
        comp[i] = i;
    for (int changed = 1; changed;) {
        changed = 0;
        for (uint32_t i = 0; i < c->n; i++)
            for (uint32_t j = 0; j < c->n; j++) {
                double dx = (double)c->x[i] - c->x[j], dy = (double)c->y[i] - c->y[j];
                double dz = (double)c->z[i] - c->z[j];
                if (c->label[i] == c->label[j] && dx * dx + dy * dy + dz * dz < d * d &&
                    comp[j] < comp[i]) {
                    comp[i] = comp[j];
                    changed = 1;
                }
            }
    }
    uint32_t count = 0;
    for (uint32_t i = 0; i < c->n; i++)
        if (comp[i] == i)
            count++;
    return count;
}

static void add(config *c, double x, double y, double z, uint32_t label)
{
    c->x[c->n] = (float)x;
    c->y[c->n] = (float)y;
    c->z[c->n] = (float)z;
    c->label[c->n++] = label;
}

static void test_split_chain(void **state)
{
    (void)state;
    config c = {.n = 0};
    for (int i = 0; i < 40; i++)
        add(&c, i * 0.9 + (i >= 20 ? 0.5 : 0.0), 5.0, 0.0, 0); /* a gap of 1.4 after 20 */
    assert_int_equal(components(&c, 1.0), 2);
    for (int i = 0; i < 40; i++)
        assert_int_equal(c.comp[i], i < 20 ? 0 : 1);
    assert_int_equal(components(&c, 1.5), 1);  /* the gap is bridged */
    assert_int_equal(components(&c, 0.5), 40); /* nothing is */
    assert_int_equal(components(&c, 0.0), 40);
    assert_int_equal(components(&c, 1e6), 1);
}

static void test_split_clusters_and_labels(void **state)
{
    (void)state;
    config c = {.n = 0};
    uint64_t seed = 7;
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < 100; i++)
            add(&c, k * 10.0 + urand(&seed), urand(&seed), urand(&seed), 0);
    assert_int_equal(components(&c, 1.0), 2);
    for (int i = 0; i < 200; i++)
        assert_int_equal(c.comp[i], i < 100 ? 0 : 1);
    /* Touching particles with different labels (different blobs) are never joined. */
    config t = {.n = 0};
    for (int i = 0; i < 10; i++)
        add(&t, i * 0.5, 0, 0, (uint32_t)(i & 1));
    assert_int_equal(components(&t, 0.6), 10);
    assert_int_equal(components(&t, 1.1), 2);
    assert_int_equal(components(&t, 1e6), 2);
}

static void test_split_ring(void **state)
{
    (void)state;
    config c = {.n = 0};
    const int m = 60;
    for (int i = 0; i < m; i++)
        add(&c, 5.0 * cos(2 * M_PI * i / m), 5.0 * sin(2 * M_PI * i / m), 0.0, 0);
    double step = 2.0 * 5.0 * sin(M_PI / m); /* chord between neighbours */
    assert_int_equal(components(&c, 1.01 * step), 1);
    /* Cut once: the ring opens into one arc (plus the particle taken out). */
    c.x[10] = c.y[10] = 100.0f;
    assert_int_equal(components(&c, 1.01 * step), 2); /* arc + the moved particle */
    /* Cut again, opposite: two arcs and the two moved particles. */
    c.x[40] = c.y[40] = -100.0f;
    assert_int_equal(components(&c, 1.01 * step), 4);
}

static void test_split_matches_brute_force(void **state)
{
    (void)state;
    uint64_t seed = 99;
    uint32_t brute[512];
    for (int trial = 0; trial < 40; trial++) {
        config c = {.n = 0};
        uint32_t n = 50 + (uint32_t)(urand(&seed) * 400), labels = 1 + (uint32_t)(urand(&seed) * 4);
        double box = 2.0 + urand(&seed) * 10.0;
        for (uint32_t i = 0; i < n; i++)
            add(&c, box * urand(&seed), box * urand(&seed), 0.3 * box * urand(&seed),
                (uint32_t)(urand(&seed) * labels));
        /* From sparse to the d/2 cells that join whole cells at once. */
        double ds[] = {0.05, 0.3, 0.7, 1.5, 4.0};
        for (size_t k = 0; k < sizeof ds / sizeof ds[0]; k++) {
            uint32_t want = components_brute(&c, ds[k], brute);
            uint32_t got = components(&c, ds[k]);
            if (got != want)
                fail_msg("trial %d n %u d %g: %u components, brute force %u", trial, n, ds[k],
                         got, want);
            /* Same partition: i and j together in one iff together in the other. */
            for (uint32_t i = 0; i < n; i++)
                assert_int_equal(c.comp[i] == c.comp[0], brute[i] == brute[0]);
        }
    }
}

/* ---- Running lamps ------------------------------------------------------------------------ */

static void run(lava_sim *s, double seconds, double dt)
{
    long steps = lround(seconds / dt);
    for (long k = 0; k < steps; k++)
        backend()->step(s, dt);
}

static void frame_of(lava_sim *s, uint32_t wants, lava_frame *f)
{
    lava_demand d;
    memset(&d, 0, sizeof d);
    d.struct_size = sizeof d;
    d.wants = wants;
    memset(f, 0, sizeof *f);
    f->struct_size = sizeof *f;
    backend()->fill_frame(s, &d, f);
}

static void test_determinism(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 600);
    lava_sim *a = make(&u), *b = make(&u);
    u.seed = 2;
    lava_sim *c = make(&u);
    for (int k = 0; k < 1000; k++) {
        backend()->step(a, 1.0 / 60.0);
        backend()->step(b, 1.0 / 60.0);
        backend()->step(c, 1.0 / 60.0);
    }
    lava_stats sa = stats_of(a), sb = stats_of(b), sc = stats_of(c);
    /* Everything but the stage times, which are wall clock, not physics. */
    assert_memory_equal(&sa, &sb, offsetof(lava_stats, stage_count));
    assert_int_equal(sa.stage_count, sb.stage_count);
    assert_true(sa.stage_count > 0 && sa.stage_count <= LAVA_STATS_MAX_STAGES);
    for (uint32_t k = 0; k < sa.stage_count; k++) {
        assert_string_equal(sa.stages[k].name, sb.stages[k].name);
        assert_true(sa.stages[k].seconds >= 0.0);
    }
    lava_frame fa, fb, fc;
    frame_of(a, LAVA_WANT_SURFACE, &fa);
    frame_of(b, LAVA_WANT_SURFACE, &fb);
    assert_int_equal(fa.group_count, fb.group_count);
    for (uint32_t g = 0; g < fa.group_count; g++) {
        assert_int_equal(fa.groups[g].ball_count, fb.groups[g].ball_count);
        assert_int_equal(fa.groups[g].blob_id, fb.groups[g].blob_id);
        assert_memory_equal(fa.groups[g].balls, fb.groups[g].balls,
                            fa.groups[g].ball_count * sizeof(lava_ball));
    }
    frame_of(c, LAVA_WANT_SURFACE, &fc);
    int differ = sc.wax_centre_height != sa.wax_centre_height || sc.mean_speed != sa.mean_speed;
    for (uint32_t i = 0; i < 600 && !differ; i++)
        differ = c->x[i] != a->x[i];
    assert_true(differ);
    backend()->destroy(a);
    backend()->destroy(b);
    backend()->destroy(c);
}

static void test_contained_at_defaults(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 800);
    lava_sim *s = make(&u);
    for (int second = 0; second < 120; second++) {
        run(s, 1.0, 1.0 / 60.0);
        assert_sane(s, "default run");
    }
    lava_stats st = stats_of(s);
    assert_true(fabs(st.sim_time - 120.0) < 1e-6);
    backend()->destroy(s);
}

/* The five phenomena, coarsely: a cold pool at first; once it is hot a column rises well
   above it and breaks into blobs that rise, collide with other wax, cool, fall and merge
   back into the pool. */
static void test_warm_up_and_cycle(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 800);
    lava_sim *s = make(&u);
    const double H = u.lamp.bottle.height;
    run(s, 10.0, 1.0 / 60.0);
    lava_stats st = stats_of(s);
    if (st.highest_wax > 0.4 * H || st.splits > 0)
        fail_msg("after 10 s of warm-up the wax is already at %g cm (%llu splits)",
                 st.highest_wax, (unsigned long long)st.splits);
    assert_true(st.pool_fraction > 0.99);
    double top = 0.0, pool_min = 1.0, pool_sum = 0.0;
    int samples = 0;
    for (int second = 10; second < 240; second++) {
        run(s, 1.0, 1.0 / 60.0);
        st = stats_of(s);
        if (st.highest_wax > top)
            top = st.highest_wax;
        if (st.pool_fraction < pool_min)
            pool_min = st.pool_fraction;
        pool_sum += st.pool_fraction;
        samples++;
    }
    if (top < 0.6 * H)
        fail_msg("in 240 s the wax rose only to %g cm of %g", top, H);
    if (st.splits < 3 || st.merges < 2 || st.collisions < 1)
        fail_msg("splits %llu, merges %llu, collisions %llu: the cycle did not run",
                 (unsigned long long)st.splits, (unsigned long long)st.merges,
                 (unsigned long long)st.collisions);
    assert_true(pool_min < 0.9);              /* wax left the pool at times */
    assert_true(pool_sum / samples > 0.4);    /* but most of it is in the pool on average */
    assert_sane(s, "cycle");
    backend()->destroy(s);
}

/* ---- Extremes ----------------------------------------------------------------------------- */

static void extreme(const char *what, setup *u, double seconds, double dt)
{
    lava_sim *s = make(u);
    run(s, seconds, dt);
    assert_sane(s, what);
    backend()->destroy(s);
}

static void test_extreme_steps(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 500);
    extreme("dt 1e-6", &u, 2000 * 1e-6, 1e-6);
    extreme("dt 0.1", &u, 20.0, 0.1);
    extreme("dt 10", &u, 30.0, 10.0); /* far beyond the host's 0.1 s: must still hold */
    /* With more particles 10 s needs more substeps than a call may take: they are capped
       and the rest of the time is dropped (said once on stderr), not simulated. */
    set(&u, "particles", 4000);
    lava_sim *s = make(&u);
    backend()->step(s, 10.0);
    assert_sane(s, "dt 10, capped");
    lava_stats st = stats_of(s);
    assert_true(st.sim_time > 0.0 && st.sim_time < 10.0);
    assert_true(s->dropped_time > 0.0);
    backend()->destroy(s);
}

static void test_extreme_counts(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 1);
    extreme("1 particle", &u, 60.0, 1.0 / 30.0);
    set(&u, "particles", 2);
    extreme("2 particles", &u, 60.0, 1.0 / 30.0);
    set(&u, "particles", 20000);
    extreme("20000 particles", &u, 0.1, 1.0 / 60.0);
}

static void test_extreme_coincident(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 400);
    lava_sim *a = make(&u), *b = make(&u);
    for (uint32_t i = 0; i < 400; i++) {
        a->x[i] = b->x[i] = 0.5f;
        a->y[i] = b->y[i] = 3.0f;
        a->z[i] = b->z[i] = -0.25f;
    }
    run(a, 2.0, 1.0 / 60.0);
    run(b, 2.0, 1.0 / 60.0);
    assert_sane(a, "all at one point");
    /* They came apart, the same way both times. */
    double spread = 0.0;
    for (uint32_t i = 0; i < 400; i++)
        spread += fabs(a->x[i] - 0.5f) + fabs(a->y[i] - 3.0f);
    assert_true(spread / 400 > 0.1 * a->spacing);
    assert_memory_equal(a->x, b->x, 400 * sizeof(float));
    backend()->destroy(a);
    backend()->destroy(b);
}

static void test_extreme_parameters(void **state)
{
    (void)state;
    struct { const char *key; double value; double seconds; } cases[] = {
        {"bond_strength", 0.0, 20.0}, {"bond_strength", 1e6, 0.2},
        {"split_distance", 0.0, 5.0}, {"split_distance", 1e6, 20.0},
        {"heat", 0.0, 20.0}, {"heat", 1e6, 20.0},
        {"cooling", 0.0, 20.0}, {"cooling", 1000.0, 20.0},
        {"bond_length", 0.5, 5.0}, {"bond_length", 2.0, 5.0},
        {"substeps", 1000.0, 0.2},
    };
    char what[64];
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        setup u = defaults();
        set(&u, "particles", 400);
        set(&u, cases[k].key, cases[k].value);
        snprintf(what, sizeof what, "%s = %g", cases[k].key, cases[k].value);
        extreme(what, &u, cases[k].seconds, 1.0 / 60.0);
    }
}

static void test_pinched_bottle(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 300);
    /* An hourglass that almost closes in the middle: r = 4 - 15.6 t + 15.6 t^2 (0.1 at t = .5). */
    u.lamp.bottle.coeff[0] = 4.0;
    u.lamp.bottle.coeff[1] = -15.6;
    u.lamp.bottle.coeff[2] = 15.6;
    u.lamp.bottle.min_radius = 0.1;
    u.lamp.bottle.max_radius = 4.0;
    set(&u, "heat", 5.0);
    extreme("pinched bottle", &u, 60.0, 1.0 / 60.0);
}

/* ---- Frames, stats, parameters ------------------------------------------------------------- */

static void test_frames(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 700);
    lava_sim *s = make(&u);
    run(s, 60.0, 1.0 / 30.0);
    lava_frame f;
    frame_of(s, 0, &f);
    assert_int_equal(f.group_count + f.point_count + f.line_count + f.mesh_count, 0);
    assert_true(f.sim_time > 59.9);

    frame_of(s, LAVA_WANT_SURFACE, &f);
    lava_stats st = stats_of(s);
    assert_int_equal(f.group_count, st.blob_count);
    assert_int_equal(f.point_count, 0);
    uint32_t balls = 0;
    for (uint32_t g = 0; g < f.group_count; g++) {
        assert_true(f.groups[g].ball_count > 0);
        for (uint32_t h = 0; h < g; h++)
            assert_int_not_equal(f.groups[g].blob_id, f.groups[h].blob_id);
        for (uint32_t k = 0; k < f.groups[g].ball_count; k++) {
            const lava_ball *b = &f.groups[g].balls[k];
            assert_true(b->radius > 1.5f * (float)s->spacing);
            assert_true(b->temperature >= 0.0f && b->temperature <= 1.0f);
            assert_true(b->y >= 0.0f && b->y <= 28.0f);
        }
        balls += f.groups[g].ball_count;
    }
    assert_int_equal(balls, 700);
    const lava_metaball_group *groups = f.groups;

    frame_of(s, LAVA_WANT_DIAGNOSTICS, &f);
    assert_int_equal(f.group_count, 0);
    assert_int_equal(f.point_count, 700);
    assert_true(f.line_count > 700 && f.line_count <= LAVA_PT_LINES_PER_PARTICLE * 700);
    for (uint32_t k = 0; k < f.line_count; k++) {
        const lava_diag_line *l = &f.lines[k];
        double d2 = 0.0;
        for (int q = 0; q < 3; q++)
            d2 += (l->a[q] - l->b[q]) * (l->a[q] - l->b[q]);
        assert_true(sqrt(d2) < s->cutoff * 1.0001);
    }
    const lava_diag_line *lines = f.lines;
    /* Steady state: the next frames reuse the same buffers. */
    backend()->step(s, 1.0 / 30.0);
    frame_of(s, LAVA_WANT_SURFACE | LAVA_WANT_DIAGNOSTICS, &f);
    assert_ptr_equal(f.groups, groups);
    assert_ptr_equal(f.lines, lines);
    backend()->destroy(s);
}

static void test_stats_and_params(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 500);
    lava_sim *s = make(&u);
    /* The stages (ABI 1.4) in step order, and only for a host whose stats struct has them. */
    static const char *const stages[] = {"neighbours", "pairs", "tension", "body", "collide", "move",
                                         "separate", "walls", "heat", "blobs"};
    lava_stats full = stats_of(s);
    assert_int_equal(full.stage_count, sizeof stages / sizeof stages[0]);
    for (uint32_t k = 0; k < full.stage_count; k++) {
        assert_string_equal(full.stages[k].name, stages[k]);
        assert_true(full.stages[k].seconds >= 0.0);
    }
    lava_stats old;
    memset(&old, 0xab, sizeof old);
    old.struct_size = offsetof(lava_stats, stage_count);
    backend()->get_stats(s, &old);
    const unsigned char *tail = (const unsigned char *)&old + offsetof(lava_stats, stage_count);
    for (size_t k = 0; k < sizeof old - offsetof(lava_stats, stage_count); k++)
        assert_int_equal(tail[k], 0xab);
    char err[256];
    assert_int_equal(backend()->set_param(s, (uint32_t)param_index("bond_strength"), 400.0, err,
                                          sizeof err), 0);
    assert_true(s->param[LAVA_PTP_BOND_STRENGTH] == 400.0);
    double dt400 = s->stable_dt;
    assert_int_equal(backend()->set_param(s, (uint32_t)param_index("bond_strength"), 1600.0, err,
                                          sizeof err), 0);
    assert_true(fabs(s->stable_dt - 0.5 * dt400) < 1e-9 * dt400); /* dt ~ 1/sqrt(B) */
    assert_int_equal(backend()->set_param(s, (uint32_t)param_index("bond_strength"), 40.0, err,
                                          sizeof err), 0);
    assert_int_equal(backend()->set_param(s, (uint32_t)param_index("particles"), 10.0, err,
                                          sizeof err), -1);
    assert_non_null(strstr(err, "particles"));
    assert_int_equal(backend()->set_param(s, 99, 1.0, err, sizeof err), -1);
    assert_int_equal(backend()->set_param(s, (uint32_t)param_index("split_distance"), 2.0, err,
                                          sizeof err), 0);
    run(s, 30.0, 1.0 / 60.0);
    lava_stats st = stats_of(s);
    assert_true(st.sim_time > 29.99 && st.sim_time < 30.01);
    assert_true(st.mean_temperature > 0.0 && st.mean_temperature < 1.0);
    assert_true(st.wax_centre_height > 0.0 && st.wax_centre_height < st.highest_wax);
    assert_true(st.pool_fraction >= 0.0 && st.pool_fraction <= 1.0);
    /* A stats struct from an older host (shorter) is left alone rather than overrun. */
    lava_stats small;
    memset(&small, 0, sizeof small);
    small.struct_size = offsetof(lava_stats, blob_count);
    backend()->get_stats(s, &small);
    assert_true(small.sim_time == 0.0);
    backend()->destroy(s);
}

static void test_memory_per_particle(void **state)
{
    (void)state;
    setup u = defaults();
    set(&u, "particles", 20000);
    struct mallinfo2 before = mallinfo2();
    lava_sim *s = make(&u);
    run(s, 0.2, 1.0 / 60.0);
    lava_frame f;
    frame_of(s, LAVA_WANT_SURFACE | LAVA_WANT_DIAGNOSTICS, &f);
    struct mallinfo2 after = mallinfo2();
    size_t used = (after.uordblks + after.hblkhd) - (before.uordblks + before.hblkhd);
    if (after.uordblks + after.hblkhd > before.uordblks + before.hblkhd) {
        double per = (double)used / 20000.0;
        if (per > 1024.0)
            fail_msg("%.0f bytes per particle", per);
    } /* else: a sanitizer's allocator, which mallinfo2 does not see */
    backend()->destroy(s);
}

/* ---- Surface tension -------------------------------------------------------------------------- */

/* The temperature at which wax is as dense as the liquid (the kit's density law). */
static double neutral_temperature(void)
{
    double want = (1.0 - 1.0 / LAVA_KIT_RHO_COLD) / LAVA_KIT_EXPANSION, lo = 0.0, hi = 1.0;
    for (int it = 0; it < 60; it++) {
        double m = 0.5 * (lo + hi), step = m * m * (3.0 - 2.0 * m);
        if (step < want)
            lo = m;
        else
            hi = m;
    }
    return LAVA_KIT_MELT_T - LAVA_KIT_MELT_RANGE + 0.5 * (lo + hi) * 2.0 * LAVA_KIT_MELT_RANGE;
}

/* A free blob mid-glass in a wide straight glass, at the neutral temperature, with the bulb
   and the cooling off (still liquid: nothing moves it but its own shape), over a cold pool
   that holds four fifths of the lamp's wax: the blob's particles on their relaxed fcc lattice
   inside a spheroid `aspect` times as tall as wide. The blob is dense index 0. */
static lava_sim *lone_blob(double aspect, double tension)
{
    /* The default lamp's spacing: 1500 particles in about 155 cm^3. */
    const double h = 0.47, volume = 20.0;
    static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    enum { MAX = 4096 };
    float *site = malloc(3 * MAX * sizeof *site);
    assert_non_null(site);
    double cube = cbrt(4.0) * h, radius = cbrt(volume * 3.0 / (4.0 * M_PI * aspect));
    uint32_t in_blob = 0, n = 0;
    /* Pass 0 the blob, pass 1 the pool: a slab 4.4 cm in radius from the bottom, as many
       layers as hold four times the blob's particles. */
    for (int pass = 0; pass < 2; pass++) {
        int span = pass ? (int)(4.4 / cube) + 2 : (int)(radius * aspect / cube) + 2;
        for (int j = pass ? 0 : -span; j <= span; j++)
            for (int i = -span; i <= span; i++)
                for (int k = -span; k <= span; k++)
                    for (int b = 0; b < 4 && n < MAX; b++) {
                        if (pass && n >= 5 * in_blob)
                            break;
                        double p[3] = {(i + basis[b][0] + 0.13) * cube,
                                       (j + basis[b][1] + 0.07) * cube,
                                       (k + basis[b][2] + 0.11) * cube};
                        int inside = pass ? p[0] * p[0] + p[2] * p[2] < 4.4 * 4.4
                                          : (p[0] * p[0] + p[2] * p[2]) / (radius * radius) +
                                                    p[1] * p[1] /
                                                        (radius * radius * aspect * aspect) <=
                                                1.0;
                        if (!inside)
                            continue;
                        site[3 * n] = (float)p[0];
                        site[3 * n + 1] = (float)(pass ? 0.3 + p[1] : 14.0 + p[1]);
                        site[3 * n + 2] = (float)p[2];
                        n++;
                    }
        if (!pass)
            in_blob = n;
    }
    assert_int_equal(n, 5 * in_blob);
    setup u = defaults();
    memset(&u.lamp.bottle, 0, sizeof u.lamp.bottle);
    u.lamp.bottle.height = 28.0;
    u.lamp.bottle.coeff[0] = u.lamp.bottle.min_radius = u.lamp.bottle.max_radius = 5.0;
    u.lamp.wax_volume = n * h * h * h;
    u.lamp.wax_fraction = u.lamp.wax_volume / (M_PI * 25.0 * 28.0);
    set(&u, "particles", n);
    set(&u, "heat", 0.0);
    set(&u, "cooling", 0.0);
    set(&u, "surface_tension", tension);
    lava_sim *s = make(&u);
    float t = (float)neutral_temperature();
    for (uint32_t i = 0; i < s->n; i++) {
        s->x[i] = site[3 * i];
        s->y[i] = site[3 * i + 1];
        s->z[i] = site[3 * i + 2];
        s->vx[i] = s->vy[i] = s->vz[i] = 0.0f;
        s->t[i] = i < in_blob ? t : 0.0f;
        s->blob[i] = i < in_blob ? 0 : 1;
    }
    free(site);
    s->blob_count = 2;
    s->blob_grounded[0] = 0;
    s->blob_grounded[1] = 1;
    s->blob_size[0] = in_blob;
    s->blob_size[1] = n - in_blob;
    s->nbr_valid = 0;
    return s;
}

/* The RMS distance of the wax's surface (as the program draws it) from the sphere about its
   centroid with its mean radius, over that radius; the surface must be one piece. */
static double surface_from_sphere(lava_sim *s)
{
    lava_frame f;
    frame_of(s, LAVA_WANT_SURFACE, &f);
    assert_int_equal(f.group_count, 2);
    /* The free blob: the group whose balls lie higher. */
    const lava_metaball_group *blob = &f.groups[0];
    if (f.groups[1].ball_count && f.groups[0].ball_count &&
        f.groups[1].balls[0].y > f.groups[0].balls[0].y)
        blob = &f.groups[1];
    lava_surface_options o = lava_surface_options_default();
    o.cell_size = 0.25;
    o.support_scale = LAVA_SESSION_WAX_SUPPORT;
    o.ball_volume = s->lamp.wax_volume / s->n;
    lava_surface *surf = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_report rep;
    assert_int_equal(lava_surface_build(surf, blob, 1, &o, &g, &rep), 0);
    lava_shape sh;
    assert_int_equal(lava_shape_measure(g.vertices, g.indices, g.index_count, NULL, 0, &sh), 0);
    double sum = 0.0, sum2 = 0.0;
    for (uint32_t v = 0; v < g.vertex_count; v++) {
        double d = 0.0;
        for (int q = 0; q < 3; q++) {
            double e = g.vertices[v].position[q] - sh.centre[q];
            d += e * e;
        }
        d = sqrt(d);
        sum += d;
        sum2 += d * d;
    }
    double mean = sum / g.vertex_count, rms = sqrt(fmax(sum2 / g.vertex_count - mean * mean, 0.0));
    lava_geometry_free(&g);
    lava_surface_destroy(surf);
    return rms / mean;
}

/* A drop pulled out 1.6 times as tall as wide, left in still liquid over the pool, is a sphere
   within 10 simulated seconds: its surface under 2% of its radius from one. With no surface tension the
   bonds hold it as it was. */
static void test_free_blob_relaxes_to_a_sphere(void **state)
{
    (void)state;
    double def = backend()->params[param_index("surface_tension")].def;
    lava_sim *held = lone_blob(1.6, 0.0), *drop = lone_blob(1.6, def);
    double start = surface_from_sphere(drop);
    run(held, 10.0, 1.0 / 60.0);
    run(drop, 10.0, 1.0 / 60.0);
    assert_sane(held, "a blob without surface tension");
    assert_sane(drop, "a drop");
    double kept = surface_from_sphere(held), round = surface_from_sphere(drop);
    print_message("a blob 1.6 times as tall as wide: %.2f%% of its radius from a sphere; 10 s "
                  "later %.2f%% (with no surface tension %.2f%%)\n", 100.0 * start,
                  100.0 * round, 100.0 * kept);
    assert_int_equal(stats_of(drop).blob_count, 2);
    assert_true(start > 0.08);
    assert_true(kept > 0.6 * start);
    assert_true(round < 0.02);
    backend()->destroy(held);
    backend()->destroy(drop);
}

/* Height over width of the free blob's particles (those above the pool), by their moments. */
static double free_blob_aspect(const lava_sim *s)
{
    double n = 0, m[3] = {0, 0, 0}, v[3] = {0, 0, 0};
    for (uint32_t i = 0; i < s->n; i++)
        if (s->y[i] > 5.0) {
            double p[3] = {s->x[i], s->y[i], s->z[i]};
            n++;
            for (int q = 0; q < 3; q++) {
                m[q] += p[q];
                v[q] += p[q] * p[q];
            }
        }
    for (int q = 0; q < 3; q++)
        v[q] = v[q] / n - (m[q] / n) * (m[q] / n);
    return sqrt(v[1] / (0.5 * (v[0] + v[2])));
}

/* A blob that has just split off is eased into its pull (over LAVA_PT_TENSION_EASE), so it
   is not snapped round in the frames where its outline moves most: a quarter of a second after
   leaving, the blob has barely changed, while the same blob long free has come most of the way
   to round. */
static void test_fresh_blob_is_eased_in(void **state)
{
    (void)state;
    double def = backend()->params[param_index("surface_tension")].def;
    lava_sim *fresh = lone_blob(1.6, def), *settled = lone_blob(1.6, def);
    settled->blob_age[0] = (float)(10.0 * LAVA_PT_TENSION_EASE);
    double start = free_blob_aspect(fresh);
    run(fresh, 0.25, 1.0 / 60.0);
    run(settled, 0.25, 1.0 / 60.0);
    double a = free_blob_aspect(fresh), b = free_blob_aspect(settled);
    print_message("a quarter of a second after it left, from %.3f tall over wide: %.3f just "
                  "freed, %.3f long free\n", start, a, b);
    assert_true(start - a < 0.25 * (start - 1.0));
    assert_true(start - b > 0.5 * (start - 1.0));
    backend()->destroy(fresh);
    backend()->destroy(settled);
}

/* A host older than ABI 1.5 hands a lamp without the room: the backend's copy has the room
   the liquid's temperatures are given for, so the lamp is the one it always was; a host that
   covers it hands its own, which warms the liquid by (room - 21) / 40. */
static void test_lamp_from_an_older_host(void **state)
{
    (void)state;
    lava_lamp host = test_lamp(), copy;
    host.room_temperature = 35.0;
    host.struct_size = offsetof(lava_lamp, room_temperature);
    lava_kit_copy_lamp(&copy, &host);
    assert_int_equal(copy.struct_size, sizeof copy);
    assert_true(copy.room_temperature == LAVA_KIT_ROOM_REFERENCE);
    assert_true(copy.bulb_power == host.bulb_power && copy.wax_volume == host.wax_volume);
    assert_true(lava_kit_room_shift(&copy) == 0.0);
    host.struct_size = sizeof host;
    lava_kit_copy_lamp(&copy, &host);
    assert_true(fabs(lava_kit_room_shift(&copy) - 14.0 / 40.0) < 1e-12);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_descriptor),
        cmocka_unit_test(test_create_refuses_bad_input),
        cmocka_unit_test(test_cold_relaxed_pool),
        cmocka_unit_test(test_collision_conserves),
        cmocka_unit_test(test_separation),
        cmocka_unit_test(test_split_chain),
        cmocka_unit_test(test_split_clusters_and_labels),
        cmocka_unit_test(test_split_ring),
        cmocka_unit_test(test_split_matches_brute_force),
        cmocka_unit_test(test_determinism),
        cmocka_unit_test(test_contained_at_defaults),
        cmocka_unit_test(test_warm_up_and_cycle),
        cmocka_unit_test(test_extreme_steps),
        cmocka_unit_test(test_extreme_counts),
        cmocka_unit_test(test_extreme_coincident),
        cmocka_unit_test(test_extreme_parameters),
        cmocka_unit_test(test_pinched_bottle),
        cmocka_unit_test(test_frames),
        cmocka_unit_test(test_stats_and_params),
        cmocka_unit_test(test_memory_per_particle),
        cmocka_unit_test(test_free_blob_relaxes_to_a_sphere),
        cmocka_unit_test(test_fresh_blob_is_eased_in),
        cmocka_unit_test(test_lamp_from_an_older_host),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
