/* The long runs' statistics (bench/stats.c): distributions on fixed bins, the distance of one
   from another (Wasserstein-1), the long-run error of a level against ultra, and its interval
   from blocks of the runs (a block bootstrap). Apart from the runs so that a test can hold
   them to distributions whose distance is known. */
#ifndef LAVA_BENCH_STATS_H
#define LAVA_BENCH_STATS_H

#include <stdint.h>

#define BENCH_HEIGHT_BINS 2048
#define BENCH_SPEED_BINS 4096
#define BENCH_INTERVAL_BLOCKS 17     /* blocks per run: 30 s of the 510 counted */
#define BENCH_INTERVAL_REPLICATES 1000
#define BENCH_INTERVAL_LEVEL 0.90

/* A distribution on `bins` equal bins from lo (values outside land in the end bins). */
typedef struct bench_hist {
    double lo, width;
    double w[BENCH_SPEED_BINS];   /* the larger of the two sizes; heights use fewer */
    int bins;
    double total;
} bench_hist;

void bench_hist_init(bench_hist *h, double lo, double hi, int bins);
/* Adds x with weight (a non-finite x or a weight not over 0 is left out). */
void bench_hist_add(bench_hist *h, double x, double weight);
double bench_hist_mean(const bench_hist *h);
/* Wasserstein-1 between two distributions on the same bins: the area between their CDFs
   (NAN when either is empty). */
double bench_hist_w1(const bench_hist *a, const bench_hist *b);
/* into += h, on the same bins. */
void bench_hist_merge(bench_hist *into, const bench_hist *h);

/* The long-run error of distributions (height, rise, fall) and a mean blob count against
   ultra's: the four relative distances into parts (height, blobs, rise, fall: each W1 over
   ultra's mean, the blob count's relative difference) and the largest of them. */
double bench_long_run_error(const bench_hist *const mine[3], double blobs,
                            const bench_hist *const ultra[3], double ultra_blobs,
                            double parts[4]);

/* One block of a run's counted samples: its share of the three distributions (on the run's
   bins) and of the blob count. */
typedef struct bench_block {
    float height[BENCH_HEIGHT_BINS], rise[BENCH_SPEED_BINS], fall[BENCH_SPEED_BINS];
    double blob_sum, samples;
} bench_block;

/* The BENCH_INTERVAL_LEVEL interval about `point`, the long-run error of the blocks `mine`
   against `ultra`'s, into *lo and *hi: each side's blocks drawn with replacement (as many as
   it has), the error computed again, BENCH_INTERVAL_REPLICATES times; the resamples' spread
   (their percentiles about their mean) laid about the point figure, floored at 0. bins: the
   three distributions' bins. The same seed gives the same interval. */
void bench_error_interval(const bench_block *const *mine, int n, const bench_block *const *ultra,
                          int ultra_n, const bench_hist *const bins[3], uint64_t seed,
                          double point, double *lo, double *hi);

#endif
