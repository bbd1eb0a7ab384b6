// box2d backend step: the host's step in whole fixed Box2D steps, each a named pipeline of
// timed stages (bonds, splits, forces, solve, check, heat, contacts, merges).
#include "sim.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

const char *const lava_b2_stage_names[LAVA_B2_STAGE_COUNT] = {
    "bonds", "splits", "forces", "solve", "check", "heat", "contacts", "merges"};
static_assert(LAVA_B2_STAGE_BONDS == 0 && LAVA_B2_STAGE_SPLITS == 1 && LAVA_B2_STAGE_FORCES == 2 &&
                  LAVA_B2_STAGE_SOLVE == 3 && LAVA_B2_STAGE_CHECK == 4 &&
                  LAVA_B2_STAGE_HEAT == 5 && LAVA_B2_STAGE_CONTACTS == 6 &&
                  LAVA_B2_STAGE_MERGES == 7 && LAVA_B2_STAGE_COUNT == 8,
              "lava_b2_stage_names is in stage order");

void lava_b2_step_once(lava_sim *s)
{
    lava_kit_profile *p = &s->profile;
    double t = lava_kit_now();
    lava_b2_stage_bonds(s);
    lava_kit_lap(p, LAVA_B2_STAGE_BONDS, &t);
    if (s->bonds_changed)
        lava_b2_blob_pass(s); // splits
    lava_kit_lap(p, LAVA_B2_STAGE_SPLITS, &t);
    lava_b2_stage_forces(s);
    lava_kit_lap(p, LAVA_B2_STAGE_FORCES, &t);
    lava_b2_stage_solve(s);
    lava_kit_lap(p, LAVA_B2_STAGE_SOLVE, &t);
    lava_b2_stage_check(s);
    lava_kit_lap(p, LAVA_B2_STAGE_CHECK, &t);
    lava_b2_stage_heat(s);
    lava_kit_lap(p, LAVA_B2_STAGE_HEAT, &t);
    lava_b2_stage_contacts(s);
    lava_kit_lap(p, LAVA_B2_STAGE_CONTACTS, &t);
    if (s->bonds_changed)
        lava_b2_blob_pass(s); // merges
    lava_kit_lap(p, LAVA_B2_STAGE_MERGES, &t);
    s->steps++;
    s->clock += s->step;
}

void lava_b2_advance(lava_sim *s, double dt)
{
    if (!(dt > 0.0))
        return; // also NaN
    if (dt > 1e6)
        dt = 1e6;
    s->sim_time += dt;
    s->pending += dt;
    double want = std::floor(s->pending / s->step + 1e-6);
    double cap = std::max(1.0, std::floor(LAVA_B2_MAX_WORK / s->n));
    if (want > cap) {
        double lost = (want - cap) * s->step;
        s->dropped += lost;
        s->pending -= lost;
        if (!s->warned_dropped) {
            s->warned_dropped = 1;
            std::fprintf(stderr, "box2d: a step of %g s needs %.0f Box2D steps; taking %.0f and "
                         "not simulating %g s (said once)\n", dt, want, cap, lost);
        }
        want = cap;
    }
    for (double k = 0; k < want; k++) {
        lava_b2_step_once(s);
        s->pending -= s->step;
    }
    if (s->pending < 0.0)
        s->pending = 0.0;
}

