/* lavabench, the benchmark: its options, the stages of a run in order (main), and the pool of
   accuracy runs that goes on beside this process's own measurements. */
#include "bench_private.h"
#include "demand.h"

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

/* The accuracy runs going on beside the parent's own measurements, and how many of them may
   run while the parent measures (bench_poll). */
static bench_pool *pool;
static int pool_limit;
static pid_t pool_owner;   /* a worker inherits `pool` but must not run it */

void bench_poll(void)
{
    if (pool && getpid() == pool_owner)
        bench_pool_poll(pool, pool_limit, 0);
}

double bench_cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

void bench_progress(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("bench: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static struct {
    char name[64];
    lava_quality level;
} default_levels[BENCH_MAX_BACKENDS];

lava_quality bench_default_level(const char *backend)
{
    for (int i = 0; i < BENCH_MAX_BACKENDS; i++)
        if (default_levels[i].name[0] && strcmp(default_levels[i].name, backend) == 0)
            return default_levels[i].level;
    return LAVA_QUALITY_FALLBACK;
}

/* lava_plugin_list's callback: each backend's name, and its default level. */
static void collect(void *user, const lava_plugin *p)
{
    char (*names)[64] = user;
    for (int i = 0; i < BENCH_MAX_BACKENDS; i++)
        if (!names[i][0]) {
            snprintf(names[i], 64, "%s", p->backend.name);
            snprintf(default_levels[i].name, sizeof default_levels[i].name, "%s",
                     p->backend.name);
            default_levels[i].level = lava_params_default_quality(&p->backend);
            return;
        }
}

static double wall_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* CPU seconds of this process and its reaped children, all threads. */
static double cpu_all(void)
{
    struct rusage self, kids;
    getrusage(RUSAGE_SELF, &self);
    getrusage(RUSAGE_CHILDREN, &kids);
    return (double)self.ru_utime.tv_sec + self.ru_utime.tv_usec * 1e-6 +
           (double)self.ru_stime.tv_sec + self.ru_stime.tv_usec * 1e-6 +
           (double)kids.ru_utime.tv_sec + kids.ru_utime.tv_usec * 1e-6 +
           (double)kids.ru_stime.tv_sec + kids.ru_stime.tv_usec * 1e-6;
}

static void usage(const char *argv0)
{
    fprintf(stderr, "usage: %s [--quick] [--out DIR] [--doc FILE.md] [--jobs N] [--long SECONDS]\n"
                    "       [--only SECTION[,SECTION...]] [--backend NAME[,NAME...]] [--plan]\n"
                    "sections: backends long convergence surface scaling mesh demand plot reference "
                    "(default: all)\n", argv0);
}

/* What the command line asks beside the config. */
typedef struct bench_options {
    double long_run;             /* --long: another length of the long runs, simulated s */
    const char *only_backends;   /* --backend's list, or NULL for all */
    int plan_only;               /* --plan */
} bench_options;

/* The command line into *c and *o; 0, or 2 (the exit status) after saying what was wrong. */
static int parse_options(int argc, char **argv, bench_config *c, bench_options *o)
{
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            c->quick = 1;
        else if (strcmp(argv[i], "--plan") == 0)
            o->plan_only = 1;
        else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc)
            c->out_dir = argv[++i];
        else if (strcmp(argv[i], "--doc") == 0 && i + 1 < argc)
            c->doc = argv[++i];
        else if (strcmp(argv[i], "--jobs") == 0 && i + 1 < argc && atoi(argv[i + 1]) > 0)
            c->jobs = atoi(argv[++i]);
        else if (strcmp(argv[i], "--long") == 0 && i + 1 < argc && atof(argv[i + 1]) >= 10)
            o->long_run = atof(argv[++i]);
        else if (strcmp(argv[i], "--only") == 0 && i + 1 < argc) {
            if (bench_parse_sections(argv[++i], &c->sections) != 0) {
                fprintf(stderr, "%s: --only %s: unknown section\n", argv[0], argv[i]);
                usage(argv[0]);
                return 2;
            }
        } else if (strcmp(argv[i], "--backend") == 0 && i + 1 < argc)
            o->only_backends = argv[++i];
        else {
            usage(argv[0]);
            return 2;
        }
    }
    if (c->quick) {
        c->warmup = 5.0;
        c->physics_time = 2.0;
        c->surface_frames = 10;
        c->whole_frames = 15;
        c->long_run = 30.0;
        c->long_skip = 10.0;
        c->halvings = 3;
    }
    if (o->long_run > 0) {
        c->long_run = o->long_run;
        c->long_skip = 0.15 * o->long_run;   /* as 90 s of the full 600 */
        if (c->quick && o->long_run == 30.0)
            c->long_skip = 10.0;
    }
    return 0;
}

/* The backends lava_plugin_list finds, and those --backend selects; 0, or 2 (the exit
   status) for a name it did not find. */
static int find_backends(const char *argv0, const char *only_backends, bench_figures *fig)
{
    lava_plugin_list(NULL, collect, NULL, fig->names);
    int n = 0;
    while (n < BENCH_MAX_BACKENDS && fig->names[n][0])
        n++;
    fig->n = n;
    for (int b = 0; b < n; b++)
        fig->selected[b] = only_backends == NULL;
    if (only_backends) {
        char buf[512];
        snprintf(buf, sizeof buf, "%s", only_backends);
        for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok;
             tok = strtok_r(NULL, ",", &save)) {
            int b = bench_backend_index(fig->names, n, tok);
            if (b < 0) {
                fprintf(stderr, "%s: --backend %s: no such backend\n", argv0, tok);
                return 2;
            }
            fig->selected[b] = 1;
        }
    }
    for (int b = 0; b < n; b++) {
        fig->any_particles |= fig->selected[b] && strcmp(fig->names[b], "particles") == 0;
        fig->any_mesh |= fig->selected[b] && strcmp(fig->names[b], "mesh") == 0;
    }
    return 0;
}

/* The accuracy runs start, jobs - 1 of them beside this process's own measurements (CPU
   time, so a run on the other core changes them little), then jobs at once. */
static void start_accuracy(const bench_config *c, bench_figures *fig)
{
    if (!(c->sections & (BENCH_LONG | BENCH_CONV)))
        return;
    pool = bench_accuracy_start(c, fig->names, fig->n, fig->selected, fig->long_ms,
                                fig->conv_ms, 1);
    pool_limit = c->jobs - 1;
    pool_owner = getpid();
    bench_poll();
}

/* This process's own sections, in order, each one's wall time into walls[its index]. */
static void own_sections(const bench_config *c, bench_figures *fig, double *walls)
{
    double ts = wall_now();
    if (c->sections & BENCH_COSTS) {
        bench_costs_measure(c, fig);
        if (fig->any_particles)
            bench_look_costs(c);
    }
    walls[0] = wall_now() - ts;
    ts = wall_now();
    if (c->sections & BENCH_SURFACE) {
        bench_progress("surface: one analytic ball against grid size");
        /* The quick run leaves out the finest cell, most of this section's time. */
        fig->balls = bench_ball_errors(fig->ball, c->quick ? 4 : BENCH_MAX_BALLS);
    }
    walls[3] = wall_now() - ts;
    ts = wall_now();
    if ((c->sections & BENCH_SCALING) && fig->any_particles)
        bench_particles_scaling(c);
    walls[4] = wall_now() - ts;
    ts = wall_now();
    if ((c->sections & BENCH_MESH) && fig->any_mesh)
        bench_mesh_blobs(c);
    walls[5] = wall_now() - ts;
    ts = wall_now();
    if (c->sections & BENCH_DEMAND)
        bench_demand(c);
    walls[6] = wall_now() - ts;
    ts = wall_now();
    if ((c->sections & BENCH_REFERENCE) && fig->any_particles)
        bench_look_reference(c);
    walls[8] = wall_now() - ts;
}

/* Waits for the accuracy runs, all jobs of them at once now, and takes their figures. */
static void finish_accuracy(const bench_config *c, bench_figures *fig)
{
    if (!pool)
        return;
    bench_progress("accuracy: this process's own measurements are done; waiting for the "
                   "accuracy runs, %d at a time", c->jobs);
    pool_limit = c->jobs;
    bench_accuracy_finish(pool, fig->acc, fig->noise, fig->series, fig->conv, fig->timing);
    pool = NULL;
}

/* What each backend and quality level costs on the same seeded scene of the default theme, and
   how far each level is from ultra (accuracy.c, surface_error.c), measured in one run so the
   ratios compare like with like. Prints tables, writes bench/results/ and the plot, and (with
   --doc) the generated section of docs/BENCHMARKS.md. Progress goes to stderr. */
int main(int argc, char **argv)
{
    bench_config c = {0, 2, BENCH_ALL, 30.0, 20.0, 60, 60, 600.0, 90.0, 0.25, 5,
                      "bench/results", NULL};
    bench_options o = {0, NULL, 0};
    static bench_figures fig;   /* large */
    int rc = parse_options(argc, argv, &c, &o);
    if (rc != 0)
        return rc;
    mkdir(c.out_dir, 0755);
    rc = find_backends(argv[0], o.only_backends, &fig);
    if (rc != 0)
        return rc;

    /* What earlier runs left here: the sections not rerun keep their figures, and the plan
       (and the order of the accuracy runs) comes from what each part cost last time. */
    bench_load_earlier(&c, &fig);
    double planned_s = bench_plan(&c, &fig);
    if (o.plan_only)
        return 0;

    double t0 = wall_now(), cpu0 = cpu_all(), walls[BENCH_SECTION_COUNT] = {0};
    start_accuracy(&c, &fig);
    own_sections(&c, &fig, walls);
    finish_accuracy(&c, &fig);
    bench_costs_from_long_runs(&c, &fig);
    walls[1] = walls[2] = wall_now() - t0;   /* the accuracy runs went on from the start */

    bench_report_tables(&c, &fig);
    bench_note_runs(&c, &fig, o.only_backends, walls);
    if (c.sections & BENCH_PLOT) {
        double ts = wall_now();
        bench_report_summary(&c, &fig);
        fig.runs[7].wall_s = wall_now() - ts;
    }
    bench_save_runs(&c, fig.runs);
    double took = wall_now() - t0;
    printf("\nCSV, plot and summary.md in %s/\n", c.out_dir);
    bench_progress("took %.1f min wall (planned %.1f), %.0f s CPU in this process and its "
                   "children (%.2f cores busy on average)", took / 60.0, planned_s / 60.0,
                   cpu_all() - cpu0, took > 0 ? (cpu_all() - cpu0) / took : 0.0);
    return 0;
}
