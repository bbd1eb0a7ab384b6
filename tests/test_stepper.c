/* The fixed-step clock and the frame statistics: steps follow wall time at any frame rate,
   slow frames are clamped, and the histogram's mean and percentile are right. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>

#include "framestats.h"
#include "stepper.h"

/* Any frame rate gives the same number of steps for the same wall time. */
static void test_rate_independent(void **state)
{
    (void)state;
    double rates[] = {24.0, 30.0, 59.94, 60.0, 144.0, 240.0};
    for (size_t r = 0; r < sizeof rates / sizeof rates[0]; r++) {
        lava_stepper s;
        lava_stepper_init(&s, 1.0 / 120.0, 0.25, 240);
        long steps = 0;
        int frames = (int)round(10.0 * rates[r]);
        for (int f = 0; f < frames; f++)
            steps += lava_stepper_advance(&s, 1.0 / rates[r], 1.0);
        /* 10 s at 120 Hz, give or take the step still accumulating. */
        assert_true(labs(steps - 1200) <= 1);
        assert_true(s.dropped == 0.0);
    }
}

static void test_time_scale(void **state)
{
    (void)state;
    lava_stepper s;
    lava_stepper_init(&s, 1.0 / 120.0, 0.25, 240);
    long steps = 0;
    for (int f = 0; f < 60; f++)
        steps += lava_stepper_advance(&s, 1.0 / 60.0, 2.0);
    assert_true(labs(steps - 240) <= 1);
}

/* A frame that took 10 s counts for 0.25 s: 30 steps, not 1200. */
static void test_slow_frame_clamped(void **state)
{
    (void)state;
    lava_stepper s;
    lava_stepper_init(&s, 1.0 / 120.0, 0.25, 240);
    assert_int_equal(lava_stepper_advance(&s, 10.0, 1.0), 30);
    assert_true(fabs(s.dropped - 9.75) < 1e-9);
    assert_int_equal(lava_stepper_advance(&s, -1.0, 1.0), 0);
    assert_int_equal(lava_stepper_advance(&s, NAN, 1.0), 0);
    assert_int_equal(lava_stepper_advance(&s, INFINITY, 1.0), 0);
}

/* A huge time scale is bounded by the step cap; the rest is dropped, not queued. */
static void test_step_cap(void **state)
{
    (void)state;
    lava_stepper s;
    lava_stepper_init(&s, 1.0 / 120.0, 0.25, 240);
    assert_int_equal(lava_stepper_advance(&s, 0.25, 1000.0), 240);
    assert_true(s.accumulator < s.step);
    assert_int_equal(lava_stepper_advance(&s, 0.0, 1000.0), 0);
}

static void test_framestats(void **state)
{
    (void)state;
    static lava_framestats fs;
    for (int i = 0; i < 99; i++)
        lava_framestats_add(&fs, 0.010);
    lava_framestats_add(&fs, 0.100);
    assert_int_equal(fs.frames, 100);
    assert_true(fabs(lava_framestats_mean(&fs) - 0.0109) < 1e-9);
    assert_true(fabs(lava_framestats_quantile(&fs, 0.99) - 0.0101) < 1e-6);
    assert_true(fabs(lava_framestats_quantile(&fs, 1.0) - 0.100) < 1e-6); /* the longest */
    lava_framestats_add(&fs, 50.0); /* past the fine bins: within 1% still */
    double longest = lava_framestats_quantile(&fs, 1.0);
    assert_true(longest >= 50.0 * 0.99 && longest <= 50.0);
}

/* Frames of 4 s (a 4K window on a slow CPU): the 99th percentile says 4 s, not 200 ms. */
static void test_framestats_slow_frames(void **state)
{
    (void)state;
    static lava_framestats fs;
    for (int i = 0; i < 100; i++)
        lava_framestats_add(&fs, 3.9 + 0.002 * i);
    double p99 = lava_framestats_quantile(&fs, 0.99);
    if (!(p99 > 3.9 && p99 <= 4.1))
        fail_msg("99th percentile of 3.9..4.1 s frames: %.3f s", p99);
    lava_framestats_add(&fs, 1e6); /* past every bin: the longest frame, not more */
    assert_true(lava_framestats_quantile(&fs, 1.0) == 1e6);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rate_independent),
        cmocka_unit_test(test_time_scale),
        cmocka_unit_test(test_slow_frame_clamped),
        cmocka_unit_test(test_step_cap),
        cmocka_unit_test(test_framestats),
        cmocka_unit_test(test_framestats_slow_frames),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
