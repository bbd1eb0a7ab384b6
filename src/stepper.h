/* Fixed-rate physics from wall-clock time: time accumulates, is clamped per frame and spent
   in whole fixed steps, so a slow frame never explodes the simulation and the lamp's speed
   does not depend on the frame rate. */
#ifndef LAVA_STEPPER_H
#define LAVA_STEPPER_H

typedef struct lava_stepper {
    double step;          /* simulated seconds per physics step */
    double max_frame;     /* wall seconds one frame may count for (a longer frame is clamped) */
    int max_steps;        /* physics steps one frame may take; time beyond them is dropped */
    double accumulator;   /* simulated seconds not yet stepped */
    double dropped;       /* simulated seconds dropped so far by the two limits */
} lava_stepper;

#define LAVA_PHYSICS_STEP (1.0 / 120.0)
#define LAVA_MAX_FRAME_TIME 0.25
#define LAVA_MAX_STEPS_PER_FRAME 240

void lava_stepper_init(lava_stepper *s, double step, double max_frame, int max_steps);

/* Adds a frame's wall time (scaled by time_scale) and returns how many fixed steps to run
   now. Negative or non-finite wall time counts as 0. */
int lava_stepper_advance(lava_stepper *s, double wall_seconds, double time_scale);

/* Adds simulated seconds (a headless frame's share) with neither limit: nothing is dropped.
   Returns how many fixed steps to run now. */
int lava_stepper_advance_simulated(lava_stepper *s, double simulated);

#endif
