/* lavabench's own parts, shared between bench.c (options, stages), costs.c, earlier.c, plan.c
   and report.c: what a level costs, the sections and their last runs, and one run's figures. */
#ifndef LAVA_BENCH_PRIVATE_H
#define LAVA_BENCH_PRIVATE_H

#include "bench.h"

#define BENCH_MAX_BALLS 8           /* cells of the analytic ball's study */

/* What one backend and level costs (costs.c), measured here or read from quality.csv. */
typedef struct bench_level_cost {
    int done;
    double physics_ms_per_sim_s;
    double surface_ms_per_frame;   /* fill_frame + surface extraction, at 600x900 */
    double triangles_per_frame;
    double frame_cpu_ms;           /* whole headless frame at 600x900, all threads */
    double frame_noise_ms;         /* its repeat-to-repeat spread (bench_frame_cpu) */
    double peak_rss_mb;
} bench_level_cost;

/* The sections in the order of their BENCH_* bits, as --only and runs.csv name them. */
#define BENCH_SECTION_COUNT 9
extern const char *const bench_section_names[BENCH_SECTION_COUNT];

/* When and how each section last ran into this folder (runs.csv): the doc says so, and the
   plan uses the wall time it took. */
typedef struct bench_section_run {
    char run[8];          /* quick or full; empty: never */
    char date[16];
    char backends[160];   /* "all" or the --backend list */
    double wall_s, long_run_s;
} bench_section_run;

/* Everything one run knows: the backends, the figures earlier runs left and this one's
   measurements over them, the plan's estimates and when each section ran. */
typedef struct bench_figures {
    char names[BENCH_MAX_BACKENDS][64];
    int n;                                   /* backends found */
    int selected[BENCH_MAX_BACKENDS];        /* --backend's, or all of them */
    int any_particles, any_mesh;             /* among the selected */
    bench_level_cost cost[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    bench_accuracy acc[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    bench_accuracy noise[BENCH_MAX_BACKENDS];
    bench_series_point series[BENCH_MAX_BACKENDS][BENCH_SERIES_MAX];
    bench_convergence conv[BENCH_MAX_BACKENDS];
    bench_ball_error ball[BENCH_MAX_BALLS];
    int balls;
    bench_section_run runs[BENCH_SECTION_COUNT];
    int earlier;                             /* the output folder had figures */
    double long_ms[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];   /* the plan's estimates */
    double conv_ms[BENCH_MAX_BACKENDS];
    bench_level_timing timing[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];   /* from long runs */
} bench_figures;

/* ---- costs.c ---- */

/* Physics and surface per simulated second at 30 frames per second: what a level costs
   (NAN when it was not measured). */
double bench_level_cost_ms(const bench_level_cost *r);
/* Every selected backend and level's cost, into fig->cost (costs of levels whose long runs
   time them wait for bench_costs_from_long_runs). */
void bench_costs_measure(const bench_config *c, bench_figures *fig);
/* The physics and surface of the costs whose long runs timed them, once those are done; a
   level whose long run did not finish loses its cost. */
void bench_costs_from_long_runs(const bench_config *c, bench_figures *fig);
/* The particles backend's cost per particle as N grows: a table and particles_scaling.csv. */
void bench_particles_scaling(const bench_config *c);
/* The mesh backend's cost per step against its blob count: a table and mesh_blobs.csv. */
void bench_mesh_blobs(const bench_config *c);
/* What each look costs (docs/LOOKS.md): whole headless frames of the default lamp at
   600x900 and 1920x1080, and each of its effects, tables and looks.csv, look_effects.csv. */
void bench_look_costs(const bench_config *c);
/* The live looks against the ray-traced image of the same moment, and the ray tracer
   against itself at four times the samples (reference.c): a table, reference.csv and
   reference.png. */
void bench_look_reference(const bench_config *c);

/* ---- earlier.c ---- */

/* --only's comma-separated list as BENCH_* bits; 0, or -1 for an unknown or empty list. */
int bench_parse_sections(const char *list, unsigned *out);
/* Whether section i (a BENCH_* bit's index) runs this time: asked for, and a backend it
   measures is selected. */
int bench_section_runs(const bench_config *c, const bench_figures *fig, int i);
/* The index of a backend by name in names[0..n), or -1. */
int bench_backend_index(char names[][64], int n, const char *name);
/* A file in the output folder, open for writing; NULL (said on stderr) if it cannot be. */
FILE *bench_open_csv(const bench_config *c, const char *file);

/* Each selected backend's default level from rest for c->warmup simulated seconds: the share
   of its step's time in each named stage (lava_stats.stages), printed and in stages.csv. */
void bench_stage_profile(const bench_config *c, const bench_figures *fig);
/* What earlier runs left in the output folder: quality.csv, convergence.csv,
   surface_ball.csv and runs.csv, into fig (the sections not rerun keep their figures). */
void bench_load_earlier(const bench_config *c, bench_figures *fig);
/* This run's entries of runs.csv for the sections it ran, walls[i] the wall time of each. */
void bench_note_runs(const bench_config *c, bench_figures *fig, const char *only_backends,
                     const double *walls);
/* Writes runs.csv. */
void bench_save_runs(const bench_config *c, const bench_section_run *runs);

/* ---- plan.c ---- */

/* Each level's expected long-run cost and each backend's convergence cost (fig->long_ms,
   fig->conv_ms), from the figures earlier runs left; prints the plan on stderr and returns
   its expected wall seconds. */
double bench_plan(const bench_config *c, bench_figures *fig);

/* ---- report.c ---- */

/* The printed tables of the sections run, and their CSV files. */
void bench_report_tables(const bench_config *c, const bench_figures *fig);
/* The plot, summary.md and (with --doc) the doc's generated section, from all the figures. */
void bench_report_summary(const bench_config *c, bench_figures *fig);

#endif
