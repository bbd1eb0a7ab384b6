/* Frame-time histogram: 0.1 ms resolution is finer than anything a user can see, and a fixed
   array keeps memory flat however long the lamp runs. */
#include "framestats.h"

#include <math.h>

void lava_framestats_add(lava_framestats *s, double seconds)
{
    if (!isfinite(seconds) || seconds < 0.0)
        seconds = 0.0;
    double bin = floor(seconds * 10000.0);
    int i = bin >= LAVA_FRAMESTATS_BINS - 1 ? LAVA_FRAMESTATS_BINS - 1 : (int)bin;
    s->bins[i]++;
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
            return (i + 1) / 10000.0;
    }
    return LAVA_FRAMESTATS_BINS / 10000.0;
}
