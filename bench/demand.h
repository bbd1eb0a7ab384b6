/* The view sizes the work, measured: a preview against a full-HD frame, the
   view-sized surface against a fixed fine one, and a physics-only run against the physics. */
#ifndef LAVA_BENCH_DEMAND_H
#define LAVA_BENCH_DEMAND_H

#include "bench.h"

/* Prints its table and writes demand.csv under c->out_dir. Returns 0, or -1 if a run of the
   program failed. */
int bench_demand(const bench_config *c);

#endif
