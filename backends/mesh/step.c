/* Mesh backend step: chunks of at most 0.1 s, each a named pipeline of timed stages (pool heat,
   blob heat, events, springs, pool ripples, collide, contain, repair). */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const lava_mh_stage_names[LAVA_MH_STAGE_COUNT] = {
    [LAVA_MH_STAGE_POOL_HEAT] = "pool_heat",
    [LAVA_MH_STAGE_BLOB_HEAT] = "blob_heat",
    [LAVA_MH_STAGE_EVENTS] = "events",
    [LAVA_MH_STAGE_SPRINGS] = "springs",
    [LAVA_MH_STAGE_RIPPLES] = "ripples",
    [LAVA_MH_STAGE_COLLIDE] = "collide",
    [LAVA_MH_STAGE_CONTAIN] = "contain",
    [LAVA_MH_STAGE_REPAIR] = "repair",
};

/* Heat changes over seconds (the fastest rate, the bulb's, is 0.5/s at heat 1) and is solved
   exactly over any dt, so each blob steps it only every HEAT_EVERY steps, a quarter of the
   blobs each step, or once HEAT_DT is due (long steps). Returns the vertices to step (the
   pool's columns and the live blobs'). */
static uint32_t mm_blob_heat(lava_sim *s, double dt)
{
    uint32_t verts = s->pool.top_count;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        b->heat_due += dt;
        if ((s->heat_tick + i) % LAVA_MH_HEAT_EVERY == 0 ||
            b->heat_due >= LAVA_MH_HEAT_DT * (1.0 - 1e-9)) {
            lava_mh_blob_heat(s, b, b->heat_due);
            b->heat_due = 0.0;
        }
        verts += s->tpl.vertex_count;
    }
    s->heat_tick++;
    return verts;
}

/* How a chunk is cut: `outer` contact passes of ho seconds, each of `inner` spring substeps
   of h. */
typedef struct mm_plan {
    int outer;
    double ho, inner, h;
} mm_plan;

/* Contact passes (collisions, glass, pool) of at most H_OUTER, each with the spring substeps
   the stiffness needs (at least `substeps` per 1/120 s), within the work cap for `verts`
   vertices. */
static mm_plan mm_plan_chunk(lava_sim *s, double dt, uint32_t verts)
{
    int outer = (int)ceil(dt / LAVA_MH_H_OUTER - 1e-9);
    outer = outer < 1 ? 1 : outer;
    double ho = dt / outer;
    s->contact_dt = ho;
    double least = ceil(s->param[LAVA_MHP_SUBSTEPS] * ho * 120.0 - 1e-9);
    double want = fmax(ceil(ho / s->stable_h - 1e-9), least);
    double cap = fmin(LAVA_MH_MAX_SUBSTEPS, floor(LAVA_MH_MAX_WORK / verts)) / outer;
    double inner = fmax(1.0, fmin(want, floor(cap)));
    double h = ho / inner;
    s->clamp_share = 1.0;
    if (h > s->stable_h * (1.0 + 1e-9)) {
        /* The work cap leaves a substep too long for these springs: soften them so it is
           stable (said once), rather than let the lamp explode. */
        s->clamp_share = lava_mh_clamp_share(s, h);
        if (!s->warned_clamp) {
            fprintf(stderr, "mesh: a step of %g s would need %.0f substeps; springs softened "
                    "to %.3g of their stiffness to stay stable\n", dt, want * outer,
                    s->clamp_share);
            s->warned_clamp = 1;
        }
    }
    return (mm_plan){outer, ho, inner, h};
}

/* One stable chunk of at most 0.1 s, stage by stage. */
static void mm_chunk(lava_sim *s, double dt)
{
    lava_kit_profile *prof = &s->profile;
    double t = lava_kit_now();
    lava_mh_pool_heat(s, dt);
    lava_kit_lap(prof, LAVA_MH_STAGE_POOL_HEAT, &t);
    uint32_t verts = mm_blob_heat(s, dt);
    lava_kit_lap(prof, LAVA_MH_STAGE_BLOB_HEAT, &t);
    lava_mh_events(s, dt);
    lava_kit_lap(prof, LAVA_MH_STAGE_EVENTS, &t);
    const mm_plan plan = mm_plan_chunk(s, dt, verts);
    for (int o = 0; o < plan.outer; o++) {
        for (int k = 0; k < (int)plan.inner; k++) {
            for (uint32_t i = 0; i < s->max_blobs; i++)
                if (s->blobs[i].alive) {
                    lava_mh_blob_substep(s, &s->blobs[i], plan.h);
                }
            s->substeps_done++;
        }
        lava_kit_lap(prof, LAVA_MH_STAGE_SPRINGS, &t);
        lava_mh_pool_substep(s, plan.ho);
        lava_kit_lap(prof, LAVA_MH_STAGE_RIPPLES, &t);
        lava_mh_collide(s);
        lava_kit_lap(prof, LAVA_MH_STAGE_COLLIDE, &t);
        for (uint32_t i = 0; i < s->max_blobs; i++)
            if (s->blobs[i].alive)
                lava_mh_blob_contain(s, &s->blobs[i], plan.ho);
        lava_kit_lap(prof, LAVA_MH_STAGE_CONTAIN, &t);
    }
    lava_mh_pool_volume_fix(s);
    lava_mh_repair(s);
    lava_kit_lap(prof, LAVA_MH_STAGE_REPAIR, &t);
    s->sim_time += dt;
}

void lava_mh_advance(lava_sim *s, double dt)
{
    if (!s || !(dt > 0.0) || !isfinite(dt))
        return;
    /* The host promises dt <= 0.1; longer steps are split rather than refused. */
    while (dt > 0.0) {
        double chunk = fmin(dt, 0.1);
        mm_chunk(s, chunk);
        dt -= chunk;
    }
}
