/* The benchmark's statistics (bench/stats.c), held to distributions whose distances are
   known: Wasserstein-1 of a shift is the shift, and the long-run error's block-bootstrap
   interval covers the true error, narrows with more blocks, widens with a lamp's slow swings,
   stays under the goal for two runs of the same lamp and is the same for the same seed. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "../bench/stats.h"

#define BINS 200            /* few bins: the resamples cost little */
#define HEIGHT_TOP 30.0     /* cm */
#define SPEED_TOP 10.0      /* cm/s */
#define SAMPLES_PER_BLOCK 120

static uint64_t rng_state;

static double uniform(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return ((rng_state >> 11) + 0.5) / 9007199254740992.0;
}

static double normal(double mean, double sd)
{
    return mean + sd * sqrt(-2 * log(uniform())) * cos(6.283185307179586 * uniform());
}

static void add_bin(float *w, double lo, double hi, double x)
{
    int i = (int)floor((x - lo) / (hi - lo) * BINS);
    w[i < 0 ? 0 : i >= BINS ? BINS - 1 : i] += 1.0f;
}

/* A run of `count` blocks: heights about `height` cm, rise and fall speeds about 1.5 and
   1.2 cm/s, blob counts about 5; each block's heights about a mean of its own that wanders
   by `swing` cm (a lamp's slow swings, correlated within the block). */
static void make_run(bench_block *blocks, int count, double height, double swing)
{
    for (int b = 0; b < count; b++) {
        bench_block *k = &blocks[b];
        memset(k, 0, sizeof *k);
        double centre = normal(height, swing);
        for (int i = 0; i < SAMPLES_PER_BLOCK; i++) {
            add_bin(k->height, 0, HEIGHT_TOP, normal(centre, 3.0));
            add_bin(k->rise, 0, SPEED_TOP, fabs(normal(1.5, 0.5)));
            add_bin(k->fall, 0, SPEED_TOP, fabs(normal(1.2, 0.4)));
            k->blob_sum += 5 + normal(0, 0.5);
        }
        k->samples = SAMPLES_PER_BLOCK;
    }
}

static bench_hist bins_h, bins_r, bins_f;
static const bench_hist *const bins[3] = {&bins_h, &bins_r, &bins_f};

static void init_bins(void)
{
    bench_hist_init(&bins_h, 0, HEIGHT_TOP, BINS);
    bench_hist_init(&bins_r, 0, SPEED_TOP, BINS);
    bench_hist_init(&bins_f, 0, SPEED_TOP, BINS);
}

/* The blocks summed, as the runs' own histograms are, and their point error. */
static double point_error(const bench_block *mine, int n, const bench_block *ultra, int nu)
{
    static bench_hist h[2][3];
    double blobs[2] = {0, 0};
    const bench_block *side[2] = {mine, ultra};
    int counts[2] = {n, nu};
    for (int s = 0; s < 2; s++) {
        double samples = 0;
        for (int k = 0; k < 3; k++)
            h[s][k] = *bins[k];
        for (int b = 0; b < counts[s]; b++) {
            const bench_block *k = &side[s][b];
            for (int i = 0; i < BINS; i++) {
                h[s][0].w[i] += k->height[i];
                h[s][1].w[i] += k->rise[i];
                h[s][2].w[i] += k->fall[i];
            }
            blobs[s] += k->blob_sum;
            samples += k->samples;
        }
        for (int k = 0; k < 3; k++)
            for (int i = 0; i < BINS; i++)
                h[s][k].total += h[s][k].w[i];
        blobs[s] /= samples;
    }
    const bench_hist *a[3] = {&h[0][0], &h[0][1], &h[0][2]};
    const bench_hist *u[3] = {&h[1][0], &h[1][1], &h[1][2]};
    double parts[4];
    return bench_long_run_error(a, blobs[0], u, blobs[1], parts);
}

static void interval_of(const bench_block *mine, int n, const bench_block *ultra, int nu,
                        uint64_t seed, double *point, double *lo, double *hi)
{
    const bench_block *pm[4 * BENCH_INTERVAL_BLOCKS], *pu[4 * BENCH_INTERVAL_BLOCKS];
    for (int i = 0; i < n; i++)
        pm[i] = &mine[i];
    for (int i = 0; i < nu; i++)
        pu[i] = &ultra[i];
    *point = point_error(mine, n, ultra, nu);
    bench_error_interval(pm, n, pu, nu, bins, seed, *point, lo, hi);
}

static bench_block level[4 * BENCH_INTERVAL_BLOCKS], ultra[4 * BENCH_INTERVAL_BLOCKS];

static void test_w1_of_a_shift_is_the_shift(void **state)
{
    (void)state;
    static bench_hist a, b;
    bench_hist_init(&a, 0, HEIGHT_TOP, 3000);
    bench_hist_init(&b, 0, HEIGHT_TOP, 3000);
    rng_state = 1;
    for (int i = 0; i < 20000; i++) {
        double x = normal(10, 2);
        bench_hist_add(&a, x, 1);
        bench_hist_add(&b, x + 1.5, 1);
    }
    assert_true(fabs(bench_hist_w1(&a, &b) - 1.5) < 0.02);
    assert_true(bench_hist_w1(&a, &a) < 1e-12);
    assert_true(fabs(bench_hist_mean(&b) - bench_hist_mean(&a) - 1.5) < 0.02);
}

/* Heights 20% higher than ultra's, all else the same: the true error is 0.2, on the height.
   Over many pairs of runs, the 90% interval holds it in most. */
static void test_interval_covers_the_true_error(void **state)
{
    (void)state;
    init_bins();
    int trials = 40, covered = 0;
    for (int t = 0; t < trials; t++) {
        rng_state = 1000 + (uint64_t)t;
        make_run(level, BENCH_INTERVAL_BLOCKS, 12.0, 1.0);
        make_run(ultra, BENCH_INTERVAL_BLOCKS, 10.0, 1.0);
        double point, lo, hi;
        interval_of(level, BENCH_INTERVAL_BLOCKS, ultra, BENCH_INTERVAL_BLOCKS, (uint64_t)t,
                    &point, &lo, &hi);
        assert_true(lo <= point && point <= hi);
        covered += lo <= 0.2 && 0.2 <= hi;
    }
    print_message("the 90%% interval held the true error in %d of %d pairs of runs\n", covered,
                  trials);
    assert_true(covered >= 31);   /* 90% of 40 is 36; binomial spread about 2 */
}

/* Four times the blocks: about half the width (the spread goes as 1/sqrt(blocks)). */
static void test_interval_narrows_with_more_blocks(void **state)
{
    (void)state;
    init_bins();
    double width[2];
    for (int m = 0; m < 2; m++) {
        int n = BENCH_INTERVAL_BLOCKS * (m ? 4 : 1);
        rng_state = 77;
        make_run(level, n, 12.0, 1.0);
        make_run(ultra, n, 10.0, 1.0);
        double point, lo, hi;
        interval_of(level, n, ultra, n, 5, &point, &lo, &hi);
        width[m] = hi - lo;
    }
    print_message("width %.4f with %d blocks a side, %.4f with %d\n", width[0],
                  BENCH_INTERVAL_BLOCKS, width[1], 4 * BENCH_INTERVAL_BLOCKS);
    assert_true(width[1] < 0.7 * width[0]);
    assert_true(width[1] > 0.3 * width[0]);
}

/* Two runs of the same lamp: the point figure is the two samples' own distance (not 0), the
   interval lies about it, and its upper end is under the 10% goal for runs this steady. The
   same seed gives the same interval, another seed nearly the same. */
static void test_same_lamp_stays_under_the_goal(void **state)
{
    (void)state;
    init_bins();
    rng_state = 9;
    make_run(level, BENCH_INTERVAL_BLOCKS, 10.0, 0.5);
    make_run(ultra, BENCH_INTERVAL_BLOCKS, 10.0, 0.5);
    double point, lo, hi, lo2, hi2, lo3, hi3;
    interval_of(level, BENCH_INTERVAL_BLOCKS, ultra, BENCH_INTERVAL_BLOCKS, 3, &point, &lo, &hi);
    interval_of(level, BENCH_INTERVAL_BLOCKS, ultra, BENCH_INTERVAL_BLOCKS, 3, &point, &lo2,
                &hi2);
    interval_of(level, BENCH_INTERVAL_BLOCKS, ultra, BENCH_INTERVAL_BLOCKS, 4, &point, &lo3,
                &hi3);
    print_message("same lamp: %.4f, interval %.4f to %.4f\n", point, lo, hi);
    assert_true(point > 0 && lo < point && hi > point && hi < 0.1);
    assert_true(lo2 == lo && hi2 == hi);
    assert_true(fabs(hi3 - hi) < 0.2 * hi);
}

/* Slow swings inside the runs (each block's mean wanders) widen the interval: the blocks
   carry the correlation that samples drawn one by one would hide. */
static void test_swings_widen_the_interval(void **state)
{
    (void)state;
    init_bins();
    double width[2];
    for (int m = 0; m < 2; m++) {
        rng_state = 31;
        make_run(level, BENCH_INTERVAL_BLOCKS, 12.0, m ? 2.0 : 0.1);
        make_run(ultra, BENCH_INTERVAL_BLOCKS, 10.0, m ? 2.0 : 0.1);
        double point, lo, hi;
        interval_of(level, BENCH_INTERVAL_BLOCKS, ultra, BENCH_INTERVAL_BLOCKS, 5, &point, &lo,
                    &hi);
        width[m] = hi - lo;
    }
    print_message("width %.4f steady, %.4f swinging\n", width[0], width[1]);
    assert_true(width[1] > 3 * width[0]);
}

static void test_no_blocks_no_interval(void **state)
{
    (void)state;
    init_bins();
    const bench_block *one[1] = {&level[0]};
    double lo = 0, hi = 0;
    bench_error_interval(one, 1, one, 0, bins, 1, 0.1, &lo, &hi);
    assert_true(isnan(lo) && isnan(hi));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_w1_of_a_shift_is_the_shift),
        cmocka_unit_test(test_interval_covers_the_true_error),
        cmocka_unit_test(test_interval_narrows_with_more_blocks),
        cmocka_unit_test(test_same_lamp_stays_under_the_goal),
        cmocka_unit_test(test_swings_widen_the_interval),
        cmocka_unit_test(test_no_blocks_no_interval),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
