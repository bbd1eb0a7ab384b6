/* Frame-time statistics for --fps: count, mean and 99th percentile from a fixed histogram,
   so a saver running for days never grows. */
#ifndef LAVA_FRAMESTATS_H
#define LAVA_FRAMESTATS_H

#define LAVA_FRAMESTATS_BINS 2000   /* 0.1 ms bins up to 200 ms; longer frames share the last */

typedef struct lava_framestats {
    unsigned long frames;
    double total;                   /* seconds of frame work */
    unsigned long bins[LAVA_FRAMESTATS_BINS];
} lava_framestats;

void lava_framestats_add(lava_framestats *s, double seconds);
double lava_framestats_mean(const lava_framestats *s);
/* Smallest time t (bin upper edge, seconds) with at least fraction q of frames at or below. */
double lava_framestats_quantile(const lava_framestats *s, double q);

#endif
