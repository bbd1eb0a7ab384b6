/* Mesh backend events: blobs born from the pool, growing out of it, landing and melting back
   into it (volume moving between them), and the repair of what must never happen. */
#include "sim.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

lava_mh_blob *lava_mh_spawn(lava_sim *s, const double centre[3], double volume, double temp,
                                int grow)
{
    if (!(volume > 0.0))
        return NULL;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (b->alive)
            continue;
        b->alive = 1;
        b->id = s->next_id++;
        b->state = grow ? LAVA_MH_GROWING : LAVA_MH_FREE;
        b->volume_full = volume;
        b->radius_full = cbrt(volume / s->tpl.unit_volume);
        b->fill = grow ? pow(LAVA_MH_SEED_SCALE, 3.0) : 1.0;
        b->fill_start = b->fill;
        b->progress = 0.0;
        b->rest_time = b->free_time = 0.0;
        b->heat_due = 0.0;
        b->pool_contact = !grow;
        b->pool_touch = b->contact_vertices = 0;
        memcpy(b->anchor, centre, sizeof b->anchor);
        memset(b->push, 0, sizeof b->push);
        lava_mh_blob_place(s, b, centre);
        for (uint32_t k = 0; k < s->tpl.vertex_count; k++)
            b->t[k] = temp;
        lava_mh_blob_heat(s, b, 0.0);
        lava_mh_blob_contain(s, b, 0.0);
        for (int j = 0; j < LAVA_MH_MAX_BLOBS; j++)
            s->touch_time[i][j] = s->touch_time[j][i] = -1e9;
        return b;
    }
    return NULL;
}

/* Is every vertex of b above the pool's surface? */
static int mm_clear_of_pool(const lava_sim *s, const lava_mh_blob *b)
{
    if (b->bmin[1] > s->pool.top_max + LAVA_MH_WALL_MARGIN)
        return 1;
    uint32_t col[4];
    double wt[4];
    for (uint32_t i = 0; i < s->tpl.vertex_count; i++) {
        const double *x = b->p + 3 * i;
        if (x[1] < lava_mh_pool_height(s, x[0], x[2], col, wt) + LAVA_MH_WALL_MARGIN)
            return 0;
    }
    return 1;
}

/* A blob is born when the pool's centre is hot enough, there is room, and wax to spare. */
static void mm_births(lava_sim *s, double dt)
{
    s->since_birth += dt;
    if (s->since_birth < LAVA_MH_BIRTH_GAP || s->param[LAVA_MHP_HEAT] <= 0.0 ||
        s->forced_blobs)
        return;
    uint32_t alive = 0;
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        if (s->blobs[i].alive && s->blobs[i].state == LAVA_MH_GROWING)
            return;
        alive += (uint32_t)s->blobs[i].alive;
    }
    if (alive >= s->max_blobs)
        return;
    double tc = lava_mh_pool_centre_temperature(s, 0.3 * s->bottom_radius);
    if (tc < LAVA_MH_BIRTH_T)
        return;
    /* Blobs of many sizes, as a real lamp sends up: between SMALLEST and 1 of the largest
       (one and a half nominal blobs, or what fits the bottle's narrowest part), evenly in
       the logarithm. The next blob's size is drawn once and waits for the pool to have its
       wax: drawn afresh at every try, only the small ones would ever find it. */
    if (!(s->birth_volume > 0.0)) {
        double fit = 4.0 / 3.0 * LAVA_MH_PI * pow(s->blob_radius_max, 3.0);
        s->birth_volume = fmin(1.5 * s->blob_volume, fit) *
                          pow(LAVA_MH_BIRTH_SMALLEST, lava_prng_uniform(&s->rng));
    }
    double volume = s->birth_volume;
    if (s->pool.volume_target - volume < LAVA_MH_POOL_RESERVE * s->lamp.wax_volume)
        return;
    double rho = 0.15 * s->bottom_radius * sqrt(lava_prng_uniform(&s->rng));
    double ang = 2.0 * LAVA_MH_PI * lava_prng_uniform(&s->rng);
    double ax = rho * cos(ang), az = rho * sin(ang), r = cbrt(volume / s->tpl.unit_volume);
    uint32_t col[4];
    double wt[4], hs = lava_mh_pool_height(s, ax, az, col, wt);
    /* Not under a blob that still sits there. */
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        const lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        double dx = b->centre[0] - ax, dz = b->centre[2] - az, rb = lava_mh_blob_radius(s, b);
        if (dx * dx + dz * dz < (rb + r) * (rb + r) && b->bmin[1] < hs + 3.0 * r)
            return;
    }
    /* The seed starts just under the pool's surface, so nothing appears out of nowhere. */
    double seed_r = r * LAVA_MH_SEED_SCALE;
    double centre[3] = {ax, hs - seed_r, az};
    lava_mh_blob *b = lava_mh_spawn(s, centre, volume, tc, 1);
    if (!b)
        return;
    s->pool.volume_target -= b->fill * b->volume_full;
    s->births++;
    s->since_birth = 0.0;
    s->birth_volume = 0.0;
}

/* Growth, landing and melting of each blob, moving volume between it and the pool. */
void lava_mh_events(lava_sim *s, double dt)
{
    uint32_t col[4];
    double wt[4];
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive)
            continue;
        double old = b->fill;
        if (b->state == LAVA_MH_GROWING) {
            /* The radius grows evenly (the volume's cube root would swell the seed a tenth
               of the full radius in its first frame) as the blob rises out of the pool. */
            b->progress = fmin(1.0, b->progress + dt / LAVA_MH_GROW_TIME);
            double share = LAVA_MH_SEED_SCALE + (1.0 - LAVA_MH_SEED_SCALE) * b->progress;
            b->fill = share * share * share;
            s->pool.volume_target -= (b->fill - old) * b->volume_full;
            double r = lava_mh_blob_radius(s, b);
            double hs = lava_mh_pool_height(s, b->anchor[0], b->anchor[2], col, wt);
            b->anchor[1] = hs + r * (-1.0 + 2.2 * b->progress);
            lava_mh_pool_drain(s, b->anchor[0], b->anchor[2], b->radius_full,
                                 LAVA_MH_POOL_DRAIN, dt);
            if (b->progress >= 1.0) {
                b->state = LAVA_MH_FREE;
                b->free_time = 0.0;
            }
        } else if (b->state == LAVA_MH_FREE) {
            b->free_time += dt;
            if (!b->pool_contact && (b->free_time > 3.0 || mm_clear_of_pool(s, b)))
                b->pool_contact = 1;
            double speed = sqrt(b->vmean[0] * b->vmean[0] + b->vmean[1] * b->vmean[1] +
                                b->vmean[2] * b->vmean[2]);
            /* Landed: touching the pool, slow and not lifting off (whatever its heat, so
               nothing can sit on the pool for ever). */
            if (b->pool_contact && b->pool_touch > 0 && speed < LAVA_MH_REST_SPEED &&
                b->vmean[1] < 0.5 * LAVA_MH_REST_SPEED)
                b->rest_time += dt;
            else
                b->rest_time = 0.0;
            if (b->rest_time >= LAVA_MH_REST_TIME && !s->forced_blobs) {
                b->state = LAVA_MH_ABSORBING;
                b->progress = 0.0;
                b->fill_start = b->fill;
                b->pool_contact = 0;
                s->absorptions++;
            }
        } else {
            /* Melting back as it grew: the radius shrinks evenly and the blob sinks under
               the pool's surface, so what is left when it goes is out of sight. */
            b->progress = fmin(1.0, b->progress + dt / LAVA_MH_ABSORB_TIME);
            double share = 1.0 - (1.0 - LAVA_MH_SEED_SCALE) * b->progress;
            b->fill = b->fill_start * share * share * share;
            if (b->progress >= 1.0) {
                s->pool.volume_target += old * b->volume_full;
                b->alive = 0;
                continue;
            }
            s->pool.volume_target += (old - b->fill) * b->volume_full;
            double r = lava_mh_blob_radius(s, b);
            double hs = lava_mh_pool_height(s, b->centre[0], b->centre[2], col, wt);
            b->anchor[0] = b->centre[0];
            b->anchor[1] = hs + r * (0.9 - 1.9 * b->progress);
            b->anchor[2] = b->centre[2];
        }
        b->pool_touch = 0;
        b->contact_vertices = 0;
    }
    mm_births(s, dt);
}

/* Finds and repairs non-finite state (counted; must never happen). */
void lava_mh_repair(lava_sim *s)
{
    for (uint32_t i = 0; i < s->max_blobs; i++) {
        lava_mh_blob *b = &s->blobs[i];
        if (!b->alive || lava_mh_blob_finite(s, b))
            continue;
        s->non_finite_found++;
        double c[3] = {0.0, 0.5 * s->lamp.bottle.height, 0.0};
        if (isfinite(b->centre[0]) && isfinite(b->centre[1]) && isfinite(b->centre[2]))
            memcpy(c, b->centre, sizeof c);
        if (!isfinite(b->fill) || !(b->fill > 0.0))
            b->fill = 1.0;
        lava_mh_blob_place(s, b, c);
        for (uint32_t k = 0; k < s->tpl.vertex_count; k++)
            b->t[k] = lava_mh_liquid_t(s, c[1]);
        lava_mh_blob_heat(s, b, 0.0);
        lava_mh_blob_contain(s, b, 0.0);
    }
    lava_mh_pool *p = &s->pool;
    double sum = p->level + p->volume_target;
    for (uint32_t k = 0; k < p->top_count; k++)
        sum += p->h[k] + p->w[k] + p->t[k];
    if (!isfinite(sum)) {
        s->non_finite_found++;
        double total = s->lamp.wax_volume;
        for (uint32_t i = 0; i < s->max_blobs; i++)
            if (s->blobs[i].alive)
                total -= s->blobs[i].volume_full * s->blobs[i].fill;
        lava_mh_pool_init(s, fmax(total, 0.0));
    }
}
