/* Frame-time statistics for --fps: count, mean and 99th percentile from a fixed histogram,
   so a saver running for days never grows. */
#ifndef LAVA_FRAMESTATS_H
#define LAVA_FRAMESTATS_H

#define LAVA_FRAMESTATS_BINS 2000       /* 0.1 ms bins up to 200 ms */
#define LAVA_FRAMESTATS_LONG_BINS 1000  /* then 1% wider each, to over an hour (4192 s) */

typedef struct lava_framestats {
    unsigned long frames;
    double total;                   /* seconds of frame work */
    double longest;
    unsigned long bins[LAVA_FRAMESTATS_BINS];
    unsigned long long_bins[LAVA_FRAMESTATS_LONG_BINS];
} lava_framestats;

void lava_framestats_add(lava_framestats *s, double seconds);
double lava_framestats_mean(const lava_framestats *s);
/* Smallest time t (bin upper edge, seconds, never past the longest frame) with at least
   fraction q of frames at or below. */
double lava_framestats_quantile(const lava_framestats *s, double q);

#endif
