/* Frame budget controller (see budget.h). Frames are judged a window at a time by their
   median, so one stalled frame (a theme switch, a window drag) changes nothing. */
#include "budget.h"

#include "params.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define INITIAL_HOLD 2            /* windows (about a second at 30 fps) */
#define DEFAULT_COST_BELOW 2.0    /* finer level's cost / this one's, before it is measured */
#define MAX_COST_BELOW 16.0

void lava_budget_init(lava_budget *b, double budget_seconds, int substep_levels)
{
    memset(b, 0, sizeof *b);
    b->budget = isfinite(budget_seconds) && budget_seconds > 0.0 ? budget_seconds : 0.0;
    b->substep_levels = substep_levels < 0 ? 0
                      : substep_levels > LAVA_BUDGET_MAX_SUBSTEP_LEVELS
                          ? LAVA_BUDGET_MAX_SUBSTEP_LEVELS : substep_levels;
    b->hold = INITIAL_HOLD;
}

static int compare_doubles(const void *pa, const void *pb)
{
    double a = *(const double *)pa, b = *(const double *)pb;
    return (a > b) - (a < b);
}

static double window_median(const lava_budget *b)
{
    double sorted[LAVA_BUDGET_WINDOW];
    memcpy(sorted, b->window, sizeof sorted);
    qsort(sorted, LAVA_BUDGET_WINDOW, sizeof sorted[0], compare_doubles);
    return sorted[LAVA_BUDGET_WINDOW / 2];
}

int lava_budget_frame(lava_budget *b, double seconds)
{
    if (b->budget <= 0.0 || !isfinite(seconds) || seconds < 0.0)
        return 0;
    b->window[b->filled++] = seconds;
    if (b->filled < LAVA_BUDGET_WINDOW)
        return 0;
    b->filled = 0;
    double median = window_median(b);
    int level = b->level;
    int coarsest = LAVA_BUDGET_SURFACE_LEVELS + b->substep_levels;
    /* The first window after going coarser says what that step saved. */
    if (level > 0 && b->cost_below[level] < 0.0) {
        double ratio = median > 0.0 ? b->cost[level - 1] / median : MAX_COST_BELOW;
        b->cost_below[level] = fmin(MAX_COST_BELOW, fmax(1.0, ratio));
    }
    b->cost[level] = median;
    b->waited++;

    if (median > LAVA_BUDGET_OVER * b->budget) {
        if (b->refined && b->hold < LAVA_BUDGET_MAX_HOLD)
            b->hold *= 2;   /* the finer level did not fit after all: wait longer next time */
        b->refined = 0;
        if (level >= coarsest)
            return 0;
        b->level = level + 1;
        b->cost_below[b->level] = -1.0;   /* measured by the next window */
        b->waited = 0;
        b->changes++;
        return 1;
    }
    b->refined = 0;
    if (level > 0 && b->waited >= b->hold) {
        double below = b->cost_below[level] > 0.0 ? b->cost_below[level] : DEFAULT_COST_BELOW;
        if (median * below < LAVA_BUDGET_HEADROOM * b->budget) {
            b->level = level - 1;
            b->waited = 0;
            b->refined = 1;
            b->changes++;
            return -1;
        }
    }
    return 0;
}

double lava_budget_surface_scale(const lava_budget *b)
{
    int k = b->level < LAVA_BUDGET_SURFACE_LEVELS ? b->level : LAVA_BUDGET_SURFACE_LEVELS;
    return pow(2.0, 0.5 * k);   /* exact powers of 2 at even levels */
}

double lava_budget_substeps(const lava_budget *b, double full, double least, int whole)
{
    int k = b->level - LAVA_BUDGET_SURFACE_LEVELS;
    if (k <= 0 || !isfinite(full) || !isfinite(least) || full <= 0.0)
        return full;
    if (k > b->substep_levels)
        k = b->substep_levels;
    double v = fmax(least, ldexp(full, -k));
    if (whole)
        v = ceil(v - 1e-9);
    return fmin(v, full);
}

int lava_budget_substep_levels(double full, double least)
{
    if (!isfinite(full) || !isfinite(least) || least <= 0.0 || full <= least)
        return 0;
    double n = ceil(log2(full / least) - 1e-9);
    return n > LAVA_BUDGET_MAX_SUBSTEP_LEVELS ? LAVA_BUDGET_MAX_SUBSTEP_LEVELS : (int)n;
}

int lava_budget_substep_param(const lava_backend *backend)
{
    int i = lava_params_role_index(backend, LAVA_ROLE_SUBSTEPS);
    if (i < 0)
        i = lava_params_role_index(backend, LAVA_ROLE_STEP_RATE);
    if (i < 0 || !backend->params[i].live || backend->params[i].type == LAVA_PARAM_BOOL)
        return -1;
    return i;
}
