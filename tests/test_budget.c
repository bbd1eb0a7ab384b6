/* The frame budget controller on synthetic frame sequences: a frame costs a fixed part, a
   surface part that shrinks with the square of the cell and a physics part that shrinks with
   the substeps, as in the program. Over budget it coarsens the surface first, then lowers the
   substeps; with headroom it restores full detail; it does not flap between levels. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <string.h>

#include "budget.h"

#define BUDGET (1.0 / 30.0)

typedef struct load {
    double fixed, surface, physics;   /* seconds per frame at full detail */
    double substeps_full, substeps_least;
} load;

/* What a frame costs at the controller's current level. */
static double frame_cost(const lava_budget *b, const load *l)
{
    double scale = lava_budget_surface_scale(b);
    double sub = lava_budget_substeps(b, l->substeps_full, l->substeps_least, 1);
    return l->fixed + l->surface / (scale * scale) + l->physics * sub / l->substeps_full;
}

/* Runs `frames` frames of the load, with +-noise relative jitter from a fixed LCG; returns
   the level changes it made. */
static unsigned long run(lava_budget *b, const load *l, int frames, double noise)
{
    static uint32_t seed = 12345;
    unsigned long before = b->changes;
    for (int f = 0; f < frames; f++) {
        seed = seed * 1664525u + 1013904223u;
        double jitter = 1.0 + noise * ((seed >> 8) / 8388608.0 - 1.0);
        lava_budget_frame(b, frame_cost(b, l) * jitter);
    }
    return b->changes - before;
}

static void test_under_budget_stays_full(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 3);
    load l = {0.005, 0.010, 0.002, 8, 1};
    assert_int_equal(run(&b, &l, 3000, 0.2), 0);
    assert_int_equal(b.level, 0);
    assert_true(lava_budget_surface_scale(&b) == 1.0);
    assert_true(lava_budget_substeps(&b, 8, 1, 1) == 8);
}

/* The surface alone is too slow: one coarser level fits (5 + 60/2 = 35 ms < 36.7 ms), and
   the physics keeps its substeps. */
static void test_surface_first(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 3);
    load l = {0.005, 0.060, 0.0, 8, 1};
    run(&b, &l, 600, 0.0);
    assert_int_equal(b.level, 1);
    assert_true(fabs(lava_budget_surface_scale(&b) - sqrt(2.0)) < 1e-12);
    assert_true(lava_budget_substeps(&b, 8, 1, 1) == 8);
}

/* Physics too slow as well: the surface goes to its coarsest before any substep is given
   up, then substeps halve until the frame fits (5 + 16 / 2 ms, and 80 ms of physics: 8 -> 4
   -> 2 substeps, 33 ms). */
static void test_then_substeps(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 3);
    load l = {0.005, 0.016, 0.080, 8, 1};
    int first_substep_level = -1;
    for (int f = 0; f < 3000; f++) {
        if (first_substep_level < 0 && lava_budget_substeps(&b, 8, 1, 1) < 8)
            first_substep_level = b.level;
        lava_budget_frame(&b, frame_cost(&b, &l));
    }
    assert_int_equal(first_substep_level, LAVA_BUDGET_SURFACE_LEVELS + 1);
    assert_int_equal(b.level, LAVA_BUDGET_SURFACE_LEVELS + 2);
    assert_true(fabs(lava_budget_surface_scale(&b) - sqrt(2.0)) < 1e-12);
    assert_true(lava_budget_substeps(&b, 8, 1, 1) == 2);
    assert_true(frame_cost(&b, &l) < BUDGET);
}

/* Nothing left to give: it stops at the coarsest level and stays there. */
static void test_coarsest_is_a_floor(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 1);
    load l = {0.100, 0.060, 0.080, 40, 20};
    run(&b, &l, 3000, 0.0);
    assert_int_equal(b.level, LAVA_BUDGET_SURFACE_LEVELS + 1);
    assert_true(lava_budget_substeps(&b, 40, 20, 1) == 20);
}

/* The scene gets cheaper (the wax pooled): full detail comes back, one level at a time, and
   then stays. */
static void test_recovers_with_headroom(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 3);
    load heavy = {0.005, 0.060, 0.080, 8, 1}, light = {0.004, 0.008, 0.006, 8, 1};
    run(&b, &heavy, 3000, 0.1);
    assert_true(b.level > LAVA_BUDGET_SURFACE_LEVELS);
    int previous = b.level;
    for (int f = 0; f < 3000; f++) {
        lava_budget_frame(&b, frame_cost(&b, &light));
        assert_true(b.level >= previous - 1 && b.level <= previous);
        previous = b.level;
    }
    assert_int_equal(b.level, 0);
    assert_true(lava_budget_substeps(&b, 8, 1, 1) == 8);
    assert_int_equal(run(&b, &light, 3000, 0.1), 0);
}

/* A level that only just fits with headroom is left alone: 40 ms at full detail, 25 ms one
   level coarser; going back would overrun, so after settling it never tries. */
static void test_no_flapping(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 0);
    load l = {0.010, 0.030, 0.0, 1, 1};
    run(&b, &l, 300, 0.05);
    assert_int_equal(b.level, 1);
    assert_true(run(&b, &l, 9000, 0.05) == 0);
    assert_int_equal(b.level, 1);
}

/* When a finer level is tried and overruns, the next try waits twice as long. */
static void test_failed_recovery_backs_off(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 0);
    /* Full detail costs 40 ms and the coarser level first seems to save little (30 ms), then
       costs 10 ms (the scene changed): going finer looks cheap, is tried, and overruns. */
    for (int f = 0; f < LAVA_BUDGET_WINDOW; f++)
        lava_budget_frame(&b, 0.040);
    assert_int_equal(b.level, 1);
    for (int f = 0; f < LAVA_BUDGET_WINDOW; f++)
        lava_budget_frame(&b, 0.030);   /* saved little: cost below 1.33 */
    int hold = b.hold;
    int tries = 0;
    for (int f = 0; f < 2000; f++) {
        int change = lava_budget_frame(&b, b.level == 0 ? 0.040 : 0.010);
        tries += change < 0;
    }
    assert_true(b.hold > hold);
    assert_true(b.hold <= LAVA_BUDGET_MAX_HOLD);
    /* The overrun also measured what the coarser level saves: no second try. */
    assert_int_equal(tries, 1);
    assert_int_equal(b.level, 1);
}

/* One stalled frame in a window (a theme switch, a drag) changes nothing. */
static void test_single_stall_ignored(void **state)
{
    (void)state;
    lava_budget b;
    lava_budget_init(&b, BUDGET, 3);
    for (int f = 0; f < 3000; f++)
        lava_budget_frame(&b, f % 7 == 0 ? 1.0 : 0.010);
    assert_int_equal(b.level, 0);
    assert_int_equal(b.changes, 0);
}

static void test_bad_input(void **state)
{
    (void)state;
    lava_budget b;
    double bad[] = {NAN, INFINITY, -1.0, -INFINITY};
    lava_budget_init(&b, BUDGET, 3);
    for (int f = 0; f < 1000; f++)
        assert_int_equal(lava_budget_frame(&b, bad[f % 4]), 0);
    assert_int_equal(b.level, 0);
    assert_int_equal(b.filled, 0);
    /* No budget (0, negative, NaN): no control at all. */
    double budgets[] = {0.0, -1.0, NAN, INFINITY};
    for (size_t i = 0; i < 4; i++) {
        lava_budget_init(&b, budgets[i], 3);
        for (int f = 0; f < 1000; f++)
            lava_budget_frame(&b, 10.0);
        assert_int_equal(b.level, 0);
    }
    lava_budget_init(&b, BUDGET, -5);
    assert_int_equal(b.substep_levels, 0);
    lava_budget_init(&b, BUDGET, 1000);
    assert_int_equal(b.substep_levels, LAVA_BUDGET_MAX_SUBSTEP_LEVELS);
    b.level = LAVA_BUDGET_SURFACE_LEVELS + 2;
    assert_true(isnan(lava_budget_substeps(&b, NAN, 1, 1)));
    assert_true(lava_budget_substeps(&b, 8, NAN, 1) == 8);
    assert_true(lava_budget_substeps(&b, -3, 1, 1) == -3);
}

/* Halvings from the user's value to the parameter's minimum, rounded up for whole numbers. */
static void test_substep_values(void **state)
{
    (void)state;
    assert_int_equal(lava_budget_substep_levels(40, 20), 1);
    assert_int_equal(lava_budget_substep_levels(8, 1), 3);
    assert_int_equal(lava_budget_substep_levels(3, 1), 2);
    assert_int_equal(lava_budget_substep_levels(1, 1), 0);
    assert_int_equal(lava_budget_substep_levels(1, 5), 0);
    assert_int_equal(lava_budget_substep_levels(1e300, 1e-300), LAVA_BUDGET_MAX_SUBSTEP_LEVELS);
    assert_int_equal(lava_budget_substep_levels(NAN, 1), 0);
    assert_int_equal(lava_budget_substep_levels(8, 0), 0);
    lava_budget b;
    lava_budget_init(&b, BUDGET, 2);
    double expect[] = {3, 2, 1};
    for (int k = 0; k <= 2; k++) {
        b.level = LAVA_BUDGET_SURFACE_LEVELS + k;
        assert_true(lava_budget_substeps(&b, 3, 1, 1) == expect[k]);
    }
    b.level = LAVA_BUDGET_SURFACE_LEVELS + 1;
    assert_true(lava_budget_substeps(&b, 3, 1, 0) == 1.5);
}

/* The knob is the one the descriptor gives the substeps role, whatever its key, and only
   where it is live. */
static void test_substep_param(void **state)
{
    (void)state;
    lava_param_desc params[] = {
        {"particles", "", LAVA_PARAM_INT, 1, 10, 5, 0},
        {"work_per_tick", "", LAVA_PARAM_INT, 1, 1000, 1, 1},
    };
    const char *roles[LAVA_ROLE_COUNT] = {[LAVA_ROLE_SUBSTEPS] = "work_per_tick"};
    lava_backend be;
    memset(&be, 0, sizeof be);
    be.params = params;
    be.param_count = 2;
    assert_int_equal(lava_budget_substep_param(&be), -1); /* no roles: no knob */
    be.role_keys = roles;
    be.role_count = LAVA_ROLE_COUNT;
    assert_int_equal(lava_budget_substep_param(&be), 1);
    params[1].live = 0;
    assert_int_equal(lava_budget_substep_param(&be), -1);
    /* A fixed-rate engine's knob is its step rate, in the role of that name. */
    params[1] = (lava_param_desc){"ticks", "", LAVA_PARAM_INT, 20, 480, 40, 1};
    const char *rate_roles[LAVA_ROLE_COUNT] = {[LAVA_ROLE_STEP_RATE] = "ticks"};
    be.role_keys = rate_roles;
    assert_int_equal(lava_budget_substep_param(&be), 1);
    params[1].type = LAVA_PARAM_BOOL;
    assert_int_equal(lava_budget_substep_param(&be), -1);
    be.param_count = 1;
    assert_int_equal(lava_budget_substep_param(&be), -1);
    assert_int_equal(lava_budget_substep_param(NULL), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_under_budget_stays_full),
        cmocka_unit_test(test_surface_first),
        cmocka_unit_test(test_then_substeps),
        cmocka_unit_test(test_coarsest_is_a_floor),
        cmocka_unit_test(test_recovers_with_headroom),
        cmocka_unit_test(test_no_flapping),
        cmocka_unit_test(test_failed_recovery_backs_off),
        cmocka_unit_test(test_single_stall_ignored),
        cmocka_unit_test(test_bad_input),
        cmocka_unit_test(test_substep_values),
        cmocka_unit_test(test_substep_param),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
