/* The plan: what the run will cost, from what the last run measured in the output folder
   (earlier.c), printed before anything runs; the accuracy runs' order comes from it too. */
#include "bench_private.h"

#include <math.h>
#include <string.h>

#define STARTUP_CPU_S 0.08    /* the program's start-up, per child run */

/* Expected CPU ms per simulated second of a level's long run: what its last long run took,
   else its physics plus the sampling, else a guess by level. */
static double long_estimate(const bench_level_cost *r, const bench_accuracy *a, int q)
{
    static const double guess[LAVA_QUALITY_COUNT] = {10, 30, 150, 800};
    if (a->done && a->cpu_s > 0 && a->long_run > 0)
        return a->cpu_s / a->long_run * 1000.0;
    if (r->done && r->physics_ms_per_sim_s > 0)
        return r->physics_ms_per_sim_s * 1.1;
    return guess[q];
}

/* This process's own time for a level: its whole frames, and its timing run unless its long
   run times it. */
static double level_estimate(const bench_config *c, const bench_level_cost *r)
{
    if (!r->done)
        return c->quick ? 3.0 : 15.0;
    double frame = isfinite(r->frame_cpu_ms) ? fmax(r->frame_cpu_ms, 0) : 5.0;
    double timing = (c->sections & BENCH_LONG)
                        ? 0
                        : (c->warmup + c->physics_time + c->surface_frames / BENCH_FRAME_RATE) *
                                  r->physics_ms_per_sim_s / 1000.0 +
                              c->surface_frames * r->surface_ms_per_frame / 1000.0;
    return timing + 2 * (2 * STARTUP_CPU_S + (c->whole_frames + 2) * frame / 1000.0);
}

typedef struct plan {
    double section_s[BENCH_SECTION_COUNT];   /* the parent's own sections */
    double serial_s;                   /* their sum */
    int tasks;
    double task_cpu_s, longest_s;      /* the accuracy runs */
    double total_s;                    /* wall, everything on `jobs` processes */
} plan;

static void make_plan(const bench_config *c, bench_figures *fig, plan *p)
{
    static const double fallback_quick[] = {0, 0, 0, 1, 8, 4, 20, 2, 10},
                        fallback_full[] = {0, 0, 0, 1, 25, 10, 60, 2, 240};
    memset(p, 0, sizeof *p);
    for (int b = 0; b < fig->n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT && fig->selected[b] && (c->sections & BENCH_COSTS);
             q++)
            p->section_s[0] += level_estimate(c, &fig->cost[b][q]);
    for (int i = 3; i < BENCH_SECTION_COUNT; i++) {
        if (!bench_section_runs(c, fig, i))
            continue;
        const char *mode = c->quick ? "quick" : "full";
        p->section_s[i] = strcmp(fig->runs[i].run, mode) == 0 && fig->runs[i].wall_s > 0
                              ? fig->runs[i].wall_s
                              : (c->quick ? fallback_quick : fallback_full)[i];
    }
    for (int i = 0; i < BENCH_SECTION_COUNT; i++)
        p->serial_s += p->section_s[i];
    double w[256];
    p->tasks = bench_accuracy_tasks(c, fig->names, fig->n, fig->selected, fig->long_ms,
                                    fig->conv_ms, w, 256);
    /* Longest first onto whichever process is free first; one of them is this process until
       its own sections are done (bench_poll keeps jobs - 1 runs going beside them). */
    double free_at[64] = {0};
    int jobs = c->jobs < 64 ? c->jobs : 64;
    free_at[0] = p->serial_s;
    for (int t = 0; t < p->tasks; t++) {
        int m = 0;
        for (int k = 1; k < jobs; k++)
            if (free_at[k] < free_at[m])
                m = k;
        free_at[m] += w[t];
        p->task_cpu_s += w[t];
        p->longest_s = fmax(p->longest_s, w[t]);
    }
    for (int k = 0; k < jobs; k++)
        p->total_s = fmax(p->total_s, free_at[k]);
}

static void print_plan(const bench_config *c, const plan *p, int earlier)
{
    bench_progress("plan: %s run, %d processes%s", c->quick ? "quick" : "full", c->jobs,
                   earlier ? ", from the figures the last run left in the output folder"
                           : " (no earlier figures in the output folder: guesses)");
    for (int i = 0; i < BENCH_SECTION_COUNT; i++)
        if (p->section_s[i] > 0)
            bench_progress("  %-12s %6.0f s (in this process)", bench_section_names[i],
                           p->section_s[i]);
    if (p->tasks)
        bench_progress("  %d accuracy runs (long, convergence): %.0f s CPU in all, the longest "
                       "%.0f s, %d at a time (%d while this process measures)",
                       p->tasks, p->task_cpu_s, p->longest_s, c->jobs,
                       c->jobs > 1 ? c->jobs - 1 : 0);
    bench_progress("  about %.1f min wall on %d idle cores", p->total_s / 60.0, c->jobs);
}

double bench_plan(const bench_config *c, bench_figures *fig)
{
    for (int b = 0; b < fig->n; b++) {
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
            fig->long_ms[b][q] = long_estimate(&fig->cost[b][q], &fig->acc[b][q], q);
        const bench_level_cost *def = &fig->cost[b][bench_default_level(fig->names[b])];
        fig->conv_ms[b] = def->done ? def->physics_ms_per_sim_s : 30.0;
    }
    plan p;
    make_plan(c, fig, &p);
    print_plan(c, &p, fig->earlier);
    return p.total_s;
}
