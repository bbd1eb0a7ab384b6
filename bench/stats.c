/* The long runs' statistics: histograms, Wasserstein-1, the long-run error and its interval
   (stats.h). */
#include "stats.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void bench_hist_init(bench_hist *h, double lo, double hi, int bins)
{
    memset(h, 0, sizeof *h);
    h->lo = lo;
    h->bins = bins;
    h->width = (hi - lo) / bins;
}

void bench_hist_add(bench_hist *h, double x, double weight)
{
    if (!isfinite(x) || !(weight > 0))
        return;
    int i = (int)floor((x - h->lo) / h->width);
    i = i < 0 ? 0 : i >= h->bins ? h->bins - 1 : i;
    h->w[i] += weight;
    h->total += weight;
}

double bench_hist_mean(const bench_hist *h)
{
    double m = 0;
    for (int i = 0; i < h->bins; i++)
        m += (h->lo + (i + 0.5) * h->width) * h->w[i];
    return h->total > 0 ? m / h->total : NAN;
}

double bench_hist_w1(const bench_hist *a, const bench_hist *b)
{
    if (!(a->total > 0) || !(b->total > 0))
        return NAN;
    double ca = 0, cb = 0, w = 0;
    for (int i = 0; i < a->bins; i++) {
        ca += a->w[i] / a->total;
        cb += b->w[i] / b->total;
        w += fabs(ca - cb) * a->width;
    }
    return w;
}

void bench_hist_merge(bench_hist *into, const bench_hist *h)
{
    for (int i = 0; i < into->bins && i < h->bins; i++)
        into->w[i] += h->w[i];
    into->total += h->total;
}

double bench_long_run_error(const bench_hist *const mine[3], double blobs,
                            const bench_hist *const ultra[3], double ultra_blobs,
                            double parts[4])
{
    parts[0] = bench_hist_w1(mine[0], ultra[0]) / bench_hist_mean(ultra[0]);
    parts[1] = fabs(blobs - ultra_blobs) / ultra_blobs;
    parts[2] = bench_hist_w1(mine[1], ultra[1]) / bench_hist_mean(ultra[1]);
    parts[3] = bench_hist_w1(mine[2], ultra[2]) / bench_hist_mean(ultra[2]);
    return fmax(fmax(parts[0], parts[1]), fmax(parts[2], parts[3]));
}

static uint64_t next_random(uint64_t *x)
{
    uint64_t z = (*x += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
}

/* n blocks drawn from blocks[0..n) with replacement, into three histograms on bins; their mean
   blob count. */
static double resample(const bench_block *const *blocks, int n, const bench_hist *const bins[3],
                       uint64_t *rng, bench_hist out[3])
{
    for (int k = 0; k < 3; k++) {
        out[k].lo = bins[k]->lo;
        out[k].width = bins[k]->width;
        out[k].bins = bins[k]->bins;
        out[k].total = 0;
        memset(out[k].w, 0, (size_t)out[k].bins * sizeof out[k].w[0]);
    }
    double blobs = 0, samples = 0;
    for (int i = 0; i < n; i++) {
        const bench_block *b = blocks[next_random(rng) % (uint64_t)n];
        const float *src[3] = {b->height, b->rise, b->fall};
        for (int k = 0; k < 3; k++)
            for (int x = 0; x < out[k].bins; x++)
                out[k].w[x] += src[k][x];
        blobs += b->blob_sum;
        samples += b->samples;
    }
    for (int k = 0; k < 3; k++)
        for (int x = 0; x < out[k].bins; x++)
            out[k].total += out[k].w[x];
    return samples > 0 ? blobs / samples : NAN;
}

static int by_value(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Blocks, not samples: a lamp's samples are correlated for tens of seconds (a pool that
   lifts, a column that stands), and a block is longer than those swings. The percentiles are
   laid about the point figure because a resampled distance adds the resampling's own spread:
   the resamples lie above the point, for a level as close to ultra as its noise all of
   them. */
void bench_error_interval(const bench_block *const *mine, int n, const bench_block *const *ultra,
                          int ultra_n, const bench_hist *const bins[3], uint64_t seed,
                          double point, double *lo, double *hi)
{
    static bench_hist a[3], u[3];   /* large */
    static double replicate[BENCH_INTERVAL_REPLICATES];
    *lo = *hi = NAN;
    if (n <= 0 || ultra_n <= 0 || !isfinite(point))
        return;
    uint64_t rng = 0x6c6176616c616d70ull ^ seed;
    const bench_hist *ma[3] = {&a[0], &a[1], &a[2]}, *mu[3] = {&u[0], &u[1], &u[2]};
    double mean = 0;
    for (int r = 0; r < BENCH_INTERVAL_REPLICATES; r++) {
        double blobs = resample(mine, n, bins, &rng, a);
        double ultra_blobs = resample(ultra, ultra_n, bins, &rng, u);
        double parts[4];
        replicate[r] = bench_long_run_error(ma, blobs, mu, ultra_blobs, parts);
        mean += replicate[r] / BENCH_INTERVAL_REPLICATES;
    }
    qsort(replicate, BENCH_INTERVAL_REPLICATES, sizeof replicate[0], by_value);
    double tail = (1.0 - BENCH_INTERVAL_LEVEL) / 2 * (BENCH_INTERVAL_REPLICATES - 1);
    *lo = fmax(0, point - (mean - replicate[(int)floor(tail)]));
    *hi = point + (replicate[(int)ceil(BENCH_INTERVAL_REPLICATES - 1 - tail)] - mean);
}
