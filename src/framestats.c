/* Frame-time histogram: 0.1 ms resolution is finer than anything a user can see, and a fixed
   array keeps memory flat however long the lamp runs. Past 200 ms (a loaded machine, a
   huge window in software GL) the bins grow by 1% each, so a percentile stays within 1%. */
#include "framestats.h"

#include <math.h>

#define SHORT_LIMIT (LAVA_FRAMESTATS_BINS / 10000.0)
#define LONG_RATIO 1.01

void lava_framestats_add(lava_framestats *s, double seconds)
{
    if (!isfinite(seconds) || seconds < 0.0)
        seconds = 0.0;
    if (seconds < SHORT_LIMIT) {
        double bin = floor(seconds * 10000.0);
        s->bins[bin >= LAVA_FRAMESTATS_BINS - 1 ? LAVA_FRAMESTATS_BINS - 1 : (int)bin]++;
    } else {
        double bin = floor(log(seconds / SHORT_LIMIT) / log(LONG_RATIO));
        s->long_bins[bin >= LAVA_FRAMESTATS_LONG_BINS - 1 ? LAVA_FRAMESTATS_LONG_BINS - 1
                                                          : (int)bin]++;
    }
    if (seconds > s->longest)
        s->longest = seconds;
    s->frames++;
    s->total += seconds;
}

double lava_framestats_mean(const lava_framestats *s)
{
    return s->frames ? s->total / (double)s->frames : 0.0;
}

double lava_framestats_quantile(const lava_framestats *s, double q)
{
    if (!s->frames)
        return 0.0;
    double need = ceil(q * (double)s->frames);
    unsigned long seen = 0;
    for (int i = 0; i < LAVA_FRAMESTATS_BINS; i++) {
        seen += s->bins[i];
        if ((double)seen >= need)
            return fmin((i + 1) / 10000.0, s->longest);
    }
    for (int i = 0; i < LAVA_FRAMESTATS_LONG_BINS; i++) {
        seen += s->long_bins[i];
        /* The last bin holds everything longer too: its edge would understate them. */
        if ((double)seen >= need)
            return i == LAVA_FRAMESTATS_LONG_BINS - 1
                       ? s->longest : fmin(SHORT_LIMIT * pow(LONG_RATIO, i + 1), s->longest);
    }
    return s->longest;
}
