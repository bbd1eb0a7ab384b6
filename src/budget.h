/* Frame budget controller: watches how long frames take against the frame budget and picks
   the detail of the next ones. Over budget it coarsens the surface first (cheap to undo, the
   physics is untouched), then lowers the backend's least substeps per step (the backend still
   takes as many as its stability needs); it never changes the amount of wax. With headroom it
   goes back one level at a time. Pure logic: the caller measures and applies. */
#ifndef LAVA_BUDGET_H
#define LAVA_BUDGET_H

#include "lavalamp/backend.h"

#define LAVA_BUDGET_WINDOW 15          /* frames judged together (their median) */
#define LAVA_BUDGET_OVER 1.1           /* a window's median above budget x this is an overrun */
#define LAVA_BUDGET_HEADROOM 0.75      /* go finer only if the finer level is expected under
                                          budget x this */
/* Each one sqrt(2) more pixels per surface cell. One: cells of 11.3 px instead of 8, just
   short of where the wax's outline shows facets (12 px at 600x900, docs/ARCHITECTURE.md,
   "Frame budget"); coarser would save more and look worse, so the budget turns to the
   substeps instead. */
#define LAVA_BUDGET_SURFACE_LEVELS 1
#define LAVA_BUDGET_MAX_SUBSTEP_LEVELS 10 /* each one halves the least substeps */
#define LAVA_BUDGET_MAX_HOLD 32        /* windows a level must last before going finer, at most */
#define LAVA_BUDGET_LEVELS (LAVA_BUDGET_SURFACE_LEVELS + LAVA_BUDGET_MAX_SUBSTEP_LEVELS + 1)

typedef struct lava_budget {
    double budget;            /* seconds per frame aimed for; not positive: no control */
    int substep_levels;       /* halvings of the least substeps the backend allows */
    int level;                /* 0: full detail; 1..SURFACE_LEVELS: coarser surface; beyond:
                                 the surface at its coarsest and substeps halved */
    double window[LAVA_BUDGET_WINDOW];
    int filled;
    /* cost[L] = median frame time last seen at level L (0 = never seen): going finer from L
       is predicted to cost cost[L] x cost[L-1] / (the cost at L when it was measured). */
    double cost[LAVA_BUDGET_LEVELS];
    double cost_below[LAVA_BUDGET_LEVELS]; /* cost[L-1] / cost[L] measured together */
    int hold;                 /* windows to wait at a level before going finer */
    int waited;               /* windows spent at this level so far */
    int refined;              /* the last change went finer (an overrun right after it
                                 doubles hold: no flapping between two levels) */
    unsigned long changes;    /* level changes so far */
} lava_budget;

/* Starts at full detail. budget_seconds not positive or not finite turns control off (the
   level stays 0); substep_levels is clamped to [0, LAVA_BUDGET_MAX_SUBSTEP_LEVELS]. */
void lava_budget_init(lava_budget *b, double budget_seconds, int substep_levels);

/* Counts one frame that took `seconds` (bad values are ignored). Returns +1 when the level
   just went coarser, -1 when finer, 0 otherwise. */
int lava_budget_frame(lava_budget *b, double seconds);

/* Multiplier on the pixels a surface cell covers: 1 at full detail, sqrt(2)^k at level k. */
double lava_budget_surface_scale(const lava_budget *b);

/* The least-substeps value to use now, from the user's `full` value and the parameter's
   minimum `least`: full / 2^k at substep level k, never below least; rounded up to a whole
   number when `whole`. Bad input gives full. */
double lava_budget_substeps(const lava_budget *b, double full, double least, int whole);

/* How many halvings take `full` down to `least` (0 if none, capped at
   LAVA_BUDGET_MAX_SUBSTEP_LEVELS). */
int lava_budget_substep_levels(double full, double least);

/* The backend's live least-substeps knob (the parameter in its substeps role, else in its
   step-rate role), as a parameter index, or -1 if it has none. */
int lava_budget_substep_param(const lava_backend *backend);

#endif
