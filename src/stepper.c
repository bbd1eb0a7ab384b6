/* Fixed-step accumulator with two safety limits: a frame counts for at most max_frame wall
   seconds, and at most max_steps steps run per frame (the rest is dropped, not queued). */
#include "stepper.h"

#include <math.h>

void lava_stepper_init(lava_stepper *s, double step, double max_frame, int max_steps)
{
    s->step = step;
    s->max_frame = max_frame;
    s->max_steps = max_steps;
    s->accumulator = 0.0;
    s->dropped = 0.0;
}

int lava_stepper_advance_simulated(lava_stepper *s, double simulated)
{
    s->accumulator += simulated;
    int steps = (int)floor(s->accumulator / s->step + 1e-9);
    s->accumulator -= steps * s->step;
    return steps;
}

int lava_stepper_advance(lava_stepper *s, double wall, double time_scale)
{
    if (!isfinite(wall) || wall < 0.0)
        wall = 0.0;
    if (wall > s->max_frame) {
        s->dropped += (wall - s->max_frame) * time_scale;
        wall = s->max_frame;
    }
    s->accumulator += wall * time_scale;
    /* A hair of tolerance so that e.g. 4 x (1/120 s) of accumulated time gives 4 steps, not 3
       plus a rounding remainder carried forever. */
    double whole = floor(s->accumulator / s->step + 1e-9);
    if (whole > s->max_steps) {
        s->dropped += (whole - s->max_steps) * s->step;
        s->accumulator -= (whole - s->max_steps) * s->step;
        whole = s->max_steps;
    }
    s->accumulator -= whole * s->step;
    if (s->accumulator < 0.0)
        s->accumulator = 0.0;
    return (int)whole;
}
