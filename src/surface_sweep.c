/* Planar wax made round (surface.h): a 2D backend's balls, all in the plane z = 0, each swept
   over the half turn on its own side of a vertical axis, as balls about SWEEP_SPACING of a
   support (as drawn) apart. A ball's axis is the middle of the run of its group's balls
   across at its height (those within a support of it, one after another with gaps under a
   support, where their fields join): so a row of the pool becomes a disc, a blob a ball, a
   column a rod, and a ball on its own stays a ball. Seen from the front the wax keeps the outline the physics gives it; in depth each
   part is as wide as it is across; every swept ball stands for about the same volume (the
   volume of a part turned about its axis grows with its distance from it). */
#include "surface_internal.h"

#include <math.h>
#include <stdlib.h>

#define SWEEP_SPACING 0.625  /* of a ball's support radius as drawn */
#define SWEEP_PI 3.14159265358979323846
#define SWEEP_MAX_COPIES 256 /* per ball: a half turn of a 150-support radius */

/* Balls a ball becomes when swept at distance r from its axis (its support drawn `scale`
   times as wide). */
static uint32_t copies_of(const lava_ball *b, double r, double scale)
{
    double spacing = SWEEP_SPACING * scale * (double)b->radius;
    if (!(spacing > 0.0) || !isfinite(r))
        return 1;
    double k = 1.0 + floor(SWEEP_PI * r / spacing);
    return k < SWEEP_MAX_COPIES ? (uint32_t)k : SWEEP_MAX_COPIES;
}

static int by_x(const void *a, const void *b)
{
    float xa = ((const surf_sweep_key *)a)->x, xb = ((const surf_sweep_key *)b)->x;
    return (xa > xb) - (xa < xb);
}

/* Each ball's axis (axis[k] for ball k of g): the middle of the run across that holds it.
   key: scratch of ball_count entries. */
static void local_axes(const lava_metaball_group *g, double scale, surf_sweep_key *key,
                       double *axis)
{
    const uint32_t n = g->ball_count;
    for (uint32_t k = 0; k < n; k++)
        key[k] = (surf_sweep_key){isfinite(g->balls[k].x) ? g->balls[k].x : 0.0f, k};
    qsort(key, n, sizeof *key, by_x);
    for (uint32_t at = 0; at < n; at++) {
        const lava_ball *b = &g->balls[key[at].ball];
        double reach = scale * b->radius, rows = b->radius, lo = b->x, hi = b->x;
        /* Outwards along x each way, through the balls at its height, until a gap. */
        for (uint32_t j = at + 1; j < n; j++) {
            const lava_ball *c = &g->balls[key[j].ball];
            if (c->x - hi > reach)
                break;
            if (fabs((double)c->y - b->y) < rows)
                hi = c->x;
        }
        for (uint32_t j = at; j-- > 0;) {
            const lava_ball *c = &g->balls[key[j].ball];
            if (lo - c->x > reach)
                break;
            if (fabs((double)c->y - b->y) < rows)
                lo = c->x;
        }
        axis[key[at].ball] = 0.5 * (lo + hi);
    }
}

int lava_surface_sweep_planar(lava_surface *s, const lava_metaball_group *groups,
                              uint32_t count, double support_scale,
                              const lava_metaball_group **out)
{
    const double scale = support_scale >= 1.0 && support_scale <= LAVA_SURFACE_MAX_SUPPORT_SCALE
                             ? support_scale
                             : 1.0;
    *out = groups;
    if (count == 0)
        return 0;
    size_t balls = 0;
    for (uint32_t c = 0; c < count; c++)
        balls += groups[c].ball_count;
    if (count > s->sweep_group_cap) {
        lava_metaball_group *g = realloc(s->sweep_groups, count * sizeof *g);
        if (!g)
            return -1;
        s->sweep_groups = g;
        s->sweep_group_cap = count;
    }
    if (balls > s->sweep_axis_cap) {
        double *a = realloc(s->sweep_axis, balls * sizeof *a);
        if (!a)
            return -1;
        s->sweep_axis = a;
        surf_sweep_key *o = realloc(s->sweep_key, balls * sizeof *o);
        if (!o)
            return -1;
        s->sweep_key = o;
        s->sweep_axis_cap = balls;
    }
    /* Each ball's axis, and how many balls the sweep makes of each group. */
    size_t total = 0, first = 0;
    for (uint32_t c = 0; c < count; c++) {
        const lava_metaball_group *g = &groups[c];
        double *axis = s->sweep_axis + first;
        local_axes(g, scale, s->sweep_key + first, axis);
        s->sweep_groups[c] = *g;
        s->sweep_groups[c].ball_count = 0;
        for (uint32_t k = 0; k < g->ball_count; k++)
            s->sweep_groups[c].ball_count += copies_of(&g->balls[k], fabs(g->balls[k].x - axis[k]), scale);
        total += s->sweep_groups[c].ball_count;
        first += g->ball_count;
    }
    if (total > s->sweep_cap) {
        lava_ball *b = realloc(s->sweep_balls, total * sizeof *b);
        if (!b)
            return -1;
        s->sweep_balls = b;
        s->sweep_cap = total;
    }
    lava_ball *next = s->sweep_balls;
    first = 0;
    for (uint32_t c = 0; c < count; c++) {
        const lava_metaball_group *g = &groups[c];
        const double *axis = s->sweep_axis + first;
        s->sweep_groups[c].balls = next;
        for (uint32_t k = 0; k < g->ball_count; k++) {
            const lava_ball *b = &g->balls[k];
            double r = (double)b->x - axis[k], side = r >= 0.0 ? 0.0 : SWEEP_PI;
            r = fabs(r);
            uint32_t n = copies_of(b, r, scale);
            for (uint32_t j = 0; j < n; j++) {
                /* The half turn from the front (z > 0) round to the back; one ball stays put. */
                double phi = n == 1 ? side : side - 0.5 * SWEEP_PI + SWEEP_PI * (j + 0.5) / n;
                *next = *b;
                next->x = (float)(axis[k] + r * cos(phi));
                next->z = (float)(r * sin(phi));
                next++;
            }
        }
        first += g->ball_count;
    }
    *out = s->sweep_groups;
    return 0;
}
