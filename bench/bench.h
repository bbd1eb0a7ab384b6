/* lavabench's parts: one seeded scene of the default theme opened as the program opens it, the
   cost and accuracy measurements run on it, and the plot. */
#ifndef LAVA_BENCH_H
#define LAVA_BENCH_H

#include <stdint.h>
#include <stdio.h>

#include "cli.h"
#include "params.h"
#include "camera.h"
#include "plugin.h"
#include "session.h"
#include "surface.h"
#include "theme.h"

#define BENCH_MAX_BACKENDS 8
#define BENCH_SEED 1
#define BENCH_DEFAULT_SEEDS 4       /* long runs of each level below ultra */
#define BENCH_ULTRA_SEEDS 2         /* ... and of ultra, the reference */
#define BENCH_SERIES_MAX 4          /* knob series runs per backend (step, amount) */
#define BENCH_FRAME_WIDTH 600
#define BENCH_FRAME_HEIGHT 900
#define BENCH_FRAME_RATE 30.0       /* frames per simulated second, as --rate's default */
#define BENCH_SURFACE_CPU_MIN 1.0   /* CPU s of surface a long run's timing takes at least */

/* The parts of a run (--only). */
enum {
    BENCH_COSTS = 1 << 0,      /* "backends": every backend and level's cost */
    BENCH_LONG = 1 << 1,       /* long-run statistics against ultra, invariants, volume */
    BENCH_CONV = 1 << 2,       /* "convergence": trajectory error for halving steps */
    BENCH_SURFACE = 1 << 3,    /* the analytic ball against grid size */
    BENCH_SCALING = 1 << 4,    /* particles: cost against particle count */
    BENCH_MESH = 1 << 5,       /* mesh: cost against blob count */
    BENCH_DEMAND = 1 << 6,     /* the view sizes the work (demand.c) */
    BENCH_PLOT = 1 << 7,       /* pareto.png, summary.md and --doc, from the CSVs */
    BENCH_REFERENCE = 1 << 8,  /* the live looks against the ray tracer (reference.c) */
    BENCH_ALL = (1 << 9) - 1
};

typedef struct bench_config {
    int quick;
    int jobs;               /* processes at once: the accuracy runs beside the measurements */
    unsigned sections;      /* BENCH_* */
    double warmup;          /* simulated seconds before anything is timed */
    double physics_time;    /* simulated seconds timed */
    int surface_frames;
    int whole_frames;
    double long_run;        /* simulated seconds of each long run */
    double long_skip;       /* its first seconds (the lamp warming up) are not counted */
    double sample_every;    /* simulated seconds between samples of a long run */
    int halvings;           /* step sizes in the convergence study */
    const char *out_dir;
    const char *doc;        /* markdown file whose generated section is replaced, or NULL */
} bench_config;

/* The level a backend runs at without --quality (its descriptor's default_quality), as
   lava_plugin_list found it when lavabench started; LAVA_QUALITY_FALLBACK for a name it
   did not find. */
lava_quality bench_default_level(const char *backend);



/* A --set KEY=VALUE as the bench writes it. */
typedef struct bench_set {
    const char *key;
    double value;
} bench_set;

/* The bench's scene (bench/scene.c): the default theme opened as the program opens it
   (session.h), at one quality level, with the given --set values and seed. 0, or -1 with err
   set. */
int bench_scene_open(lava_session *s, const char *backend, lava_quality quality,
                     const bench_set *sets, int set_count, uint64_t seed, char *err,
                     size_t err_size);
/* Closes a scene bench_scene_open opened. */
void bench_scene_close(lava_session *s);
/* Steps the physics for `seconds`, giving finished accuracy runs their next job meanwhile. */
void bench_scene_run(lava_session *s, double seconds);
/* What the program asks of the backend for its first frame of the whole lamp at
   BENCH_FRAME_WIDTH x BENCH_FRAME_HEIGHT and BENCH_FRAME_RATE. */
void bench_view_demand(const lava_session *s, uint32_t wants, lava_demand *demand);
/* The program's view of a fresh window of that size, kept from frame to frame as the program
   keeps it: the camera, whether it has turned square-on to a planar frame, the demand. */
typedef struct bench_view {
    lava_camera camera;
    int planar_view;
    lava_demand demand;           /* wants the surface */
} bench_view;
void bench_view_init(const lava_session *s, bench_view *v);
/* The program's next frame of that view, into s->frame and s->wax (the first planar frame
   turns the view square-on, and its demand follows). */
void bench_scene_frame(lava_session *s, bench_view *v);
/* Sets a live parameter of the running scene by key; 0 or -1. */
int bench_scene_set(lava_session *s, const char *key, double value);

/* Runs lavalamp's main with argv in a child, stdout discarded and stderr into the file `log`
   (NULL: this process's): 0 and its CPU seconds (all threads) and, when rss_mb is not NULL,
   its peak resident memory; -1 if it failed. */
int bench_run_program(char **argv, int argc, double *cpu_s, double *rss_mb, const char *log);

/* CPU ms per whole frame: argv (argc entries, one of them "--frames" followed by a slot the
   function fills) run with 1 and with 1 + frames frames, alternately, reps_min to reps_max
   times (fewer when the spread is already under 3% of the difference); the least of each,
   subtracted, so start-up cancels. noise_ms: the larger spread of the two, per frame: a
   figure under about twice that is not resolved. -1 if a run failed. */
int bench_frame_cpu(char **argv, int argc, int frames, int reps_min, int reps_max,
                    double *ms, double *noise_ms, double *rss_mb);

/* Starts and reaps the accuracy runs going on beside the caller's measurement; call it
   between measurements of a few seconds. */
void bench_poll(void);

/* One line of progress on stderr, after "bench: ". */
void bench_progress(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
/* This process's CPU seconds so far, all threads. */
double bench_cpu_now(void);

/* Accuracy against ultra, per backend and level (accuracy.c). */
typedef struct bench_accuracy {
    /* Long run */
    int done;
    double samples;
    double cpu_s, long_run;   /* the run's CPU seconds, and its simulated seconds */
    double mean_height, mean_blobs, mean_rise, mean_fall;
    double w1_height, w1_rise, w1_fall;   /* against ultra, cm and cm/s */
    double err_height, err_blobs, err_rise, err_fall, err_longrun; /* relative to ultra */
    double err_lo, err_hi;    /* err_longrun's 90% interval (a block bootstrap) */
    double runs;              /* seeds pooled */
    double volume_ratio;      /* enclosed surface volume / wax volume, mean over samples */
    /* How the wax looks, from the wax drawn at the volume samples (NAN: not measured) */
    double volume_worst;      /* the largest |enclosed / wax - 1| of any blob (metaball wax) */
    double smoothness;        /* free blobs' RMS from their moment ellipsoids over their mean
                                 radii (a 2D backend's: of their outlines), volume-weighted */
    double aspect_rise, aspect_fall;      /* free blobs' height / width, volume-weighted */
    double pool_cover;        /* share of the samples whose pool (the largest blob, on the
                                 bottom) holds over half the wax */
    double pool_lifted;       /* share of the samples with over 0.7 of the wax in one blob
                                 off the bottom and the bulb bare */
    double bulb_bare;         /* share of the samples with no wax over the bulb */
    double contact_max, contact_median;   /* each sample's deepest interpenetration of two
                                             blobs, over the samples, cm */
    uint64_t outside_glass, non_finite;
} bench_accuracy;

/* A level's physics and surface cost, timed on its seed's long run as it goes (the warm-up is
   the run's own, not repeated for the timing): the physics over the simulated seconds
   [warmup, warmup + physics_time), then fill and surface at 600x900 of frames 1/30 s apart
   from the first counted sample after that (the full run's 90 s), at least surface_frames of
   them and BENCH_SURFACE_CPU_MIN of CPU (more frames there cost only their surfaces). The
   statistics are the untimed run's, bit for bit (filling a frame changes no backend's state). */
typedef struct bench_level_timing {
    int done;
    double physics_cpu_s, physics_sim_s;
    double surface_cpu_s, triangles;   /* sums over the frames */
    int surface_frames;
} bench_level_timing;

/* The same timing without the long run's statistics (a run whose sections leave out the long
   runs): counting starts once the physics is timed, and the run stops after surface_frames
   frames (more would cost their physics too).
   0, or -1 if the scene did not open. */
int bench_time_level(const bench_config *c, const char *backend, lava_quality q,
                     bench_level_timing *t);

typedef struct bench_convergence {
    int count;
    double step[8];           /* substep length, s */
    double rms[8];            /* RMS position error after 1 s against the finest, cm */
    double order[8];          /* log2(rms[i] / rms[i+1]) */
    double finest;            /* the reference's step, s */
    char knob[32];            /* the parameter that forced the step */
} bench_convergence;

/* One run of a backend's default level with one resolution knob changed: the step (the
   knob that forces it, finer) or the amount of wax elements (particles, bodies), against
   ultra: what that knob buys in the long-run statistics. */
typedef struct bench_series_point {
    char knob[32];
    double value, base;       /* the knob's value in the run, and at the default level */
    bench_accuracy acc;
} bench_series_point;

/* The long runs (every selected backend x level, each level below ultra at
   BENCH_DEFAULT_SEEDS seeds, and the knob series) and each selected backend's convergence
   study, as c->sections
   asks, in worker processes, the dearest first by long_ms (expected CPU ms per simulated
   second of a long run, per backend and level) and conv_ms (the default level's physics).
   start queues them (allocate_runs 0: only to read the weights); poll starts tasks up to
   `limit` running and reaps the finished (block: until all are done), returning how many
   are not finished; finish waits for the rest and fills the results of the sections run
   (timing: each level's, from its BENCH_SEED long run; may be NULL). */
typedef struct bench_pool bench_pool;
bench_pool *bench_accuracy_start(const bench_config *c, char names[][64], int backends,
                                 const int *selected,
                                 const double long_ms[][LAVA_QUALITY_COUNT],
                                 const double *conv_ms, int allocate_runs);
int bench_pool_poll(bench_pool *p, int limit, int block);
void bench_accuracy_finish(bench_pool *p, bench_accuracy acc[][LAVA_QUALITY_COUNT],
                           bench_accuracy *noise, bench_series_point series[][BENCH_SERIES_MAX],
                           bench_convergence *conv,
                           bench_level_timing timing[][LAVA_QUALITY_COUNT]);
/* The expected CPU seconds of each task start would queue, dearest first; their count. */
int bench_accuracy_tasks(const bench_config *c, char names[][64], int backends,
                         const int *selected, const double long_ms[][LAVA_QUALITY_COUNT],
                         const double *conv_ms, double *weights, int max);
/* Simulated seconds the convergence study warms its shared initial state. */
double bench_conv_warmup(const bench_config *c);

/* The single analytic ball against grid size (surface_error.c). */
typedef struct bench_ball_error {
    double cell;              /* cm */
    double volume_error;      /* relative */
    double hausdorff;         /* cm, two-sided (sphere sampled) */
    uint32_t triangles;
} bench_ball_error;
/* The ball's errors at up to max cells, coarsest first, into out; how many. */
int bench_ball_errors(bench_ball_error *out, int max);
/* The signed volume a closed triangle mesh encloses, and (when centroid is not NULL) its
   centroid. */
double bench_geometry_volume(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                             double centroid[3]);

/* Error against cost, one polyline per backend (plot.c). */
typedef struct bench_plot_point {
    double cost, error;
    double lo, hi;            /* the error's interval, drawn as a bar (NAN: none) */
} bench_plot_point;
/* pareto.png at path: one polyline of levels per backend; 0, or -1 with err set. */
int bench_plot_write(const char *path, char names[][64], int backends,
                     bench_plot_point pts[][LAVA_QUALITY_COUNT], char *err, size_t err_size);
/* reference.png at path: each look's colour difference from the ray-traced image against
   its cost, a labelled point each; 0, or -1 with err set. */
int bench_plot_reference(const char *path, char labels[][64], const bench_plot_point *pts,
                         int count, char *err, size_t err_size);
/* knobs.png at path: each backend's long-run error (with its interval) against each knob of
   its series, the knob's value over the default level's (the default's own pooled figure at
   1), log axis; 0, or -1 with err set. */
int bench_plot_knobs(const char *path, char names[][64], int backends,
                     const bench_series_point series[][BENCH_SERIES_MAX],
                     const bench_accuracy *defaults, char *err, size_t err_size);

#endif
