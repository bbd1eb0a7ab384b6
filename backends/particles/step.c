/* Particle backend step: the host's step in stable substeps, each a named pipeline of timed
   stages (neighbours, pairs, tension, body, collide, move, separate, walls, heat), and the blob pass. */
#include "sim.h"

#include <math.h>
#include <stdio.h>

const char *const lava_pt_stage_names[LAVA_PT_STAGE_COUNT] = {
    [LAVA_PT_STAGE_NEIGHBOURS] = "neighbours",
    [LAVA_PT_STAGE_PAIRS] = "pairs",
    [LAVA_PT_STAGE_TENSION] = "tension",
    [LAVA_PT_STAGE_BODY] = "body",
    [LAVA_PT_STAGE_COLLIDE] = "collide",
    [LAVA_PT_STAGE_MOVE] = "move",
    [LAVA_PT_STAGE_SEPARATE] = "separate",
    [LAVA_PT_STAGE_WALLS] = "walls",
    [LAVA_PT_STAGE_HEAT] = "heat",
    [LAVA_PT_STAGE_BLOBS] = "blobs",
};

/* One substep of h seconds, each stage timed into the profile (the clock never reaches the
   physics). */
void lava_pt_substep(lava_sim *s, double h)
{
    lava_kit_profile *p = &s->profile;
    double t = lava_kit_now();
    lava_pt_stage_neighbours(s);
    lava_kit_lap(p, LAVA_PT_STAGE_NEIGHBOURS, &t);
    lava_pt_stage_pairs(s, h);
    lava_kit_lap(p, LAVA_PT_STAGE_PAIRS, &t);
    lava_pt_stage_tension(s);
    lava_kit_lap(p, LAVA_PT_STAGE_TENSION, &t);
    lava_pt_stage_body(s, h);
    lava_kit_lap(p, LAVA_PT_STAGE_BODY, &t);
    lava_pt_stage_collide(s);
    lava_kit_lap(p, LAVA_PT_STAGE_COLLIDE, &t);
    lava_pt_stage_move(s, h);
    lava_kit_lap(p, LAVA_PT_STAGE_MOVE, &t);
    lava_pt_stage_separate(s);
    lava_kit_lap(p, LAVA_PT_STAGE_SEPARATE, &t);
    lava_pt_stage_walls(s);
    lava_kit_lap(p, LAVA_PT_STAGE_WALLS, &t);
    lava_pt_stage_heat(s, h);
    lava_kit_lap(p, LAVA_PT_STAGE_HEAT, &t);
    s->substeps_done++;
}

void lava_pt_advance(lava_sim *s, double dt)
{
    if (!(dt > 0.0))
        return; /* also NaN */
    if (dt > 1e6)
        dt = 1e6;
    double min_sub = s->param[LAVA_PTP_SUBSTEPS];
    double cap = floor(LAVA_PT_MAX_WORK / (double)s->n);
    if (cap > LAVA_PT_MAX_SUBSTEPS) cap = LAVA_PT_MAX_SUBSTEPS;
    if (cap < 8.0) cap = 8.0;
    if (cap < min_sub) cap = min_sub;
    double need = ceil(dt / s->stable_dt);
    if (need < min_sub)
        need = min_sub;
    double h;
    uint32_t count;
    if (need > cap) {
        count = (uint32_t)cap;
        h = s->stable_dt;
        double lost = dt - h * count;
        s->dropped_time += lost;
        if (!s->warned_dropped) {
            s->warned_dropped = 1;
            fprintf(stderr, "particles: a step of %g s needs %.0f substeps of %g s; taking %u "
                    "and not simulating %g s (said once; see docs/backend-particles.md)\n",
                    dt, need, s->stable_dt, count, lost);
        }
    } else {
        count = (uint32_t)need;
        h = dt / count;
    }
    for (uint32_t k = 0; k < count; k++) {
        lava_pt_substep(s, h);
        s->sim_time += h;
        s->since_pass += h;
        if (s->since_pass >= LAVA_PT_BLOB_INTERVAL) {
            s->since_pass = 0.0;
            double t = lava_kit_now();
            lava_pt_blob_pass(s, 1);
            lava_kit_lap(&s->profile, LAVA_PT_STAGE_BLOBS, &t);
        }
    }
}
