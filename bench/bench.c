/* lavabench: what each backend and quality level costs on the same seeded scene of the default
   theme, and how far each level is from ultra (accuracy.c, surface_error.c), measured in one run
   so the ratios compare like with like. Prints tables, writes bench/results/ and the plot, and
   (with --doc) the generated section of docs/BENCHMARKS.md. Progress goes to stderr. */
#include "bench.h"
#include "demand.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "app.h"
#include "camera.h"
#include "geometry.h"
#include "lathe.h"
#include "stepper.h"
#include "surface.h"

#define DOC_BEGIN "<!-- lavabench: generated from here -->"
#define DOC_END "<!-- lavabench: generated up to here -->"
#define LONGRUN_GOAL 0.10             /* the default within 10% of ultra's statistics ... */
#define COST_GOAL 20.0                /* ... at no more than a twentieth of its cost */

typedef struct level_cost {
    int done;
    double physics_ms_per_sim_s;
    double surface_ms_per_frame;   /* fill_frame + surface extraction, at 600x900 */
    double triangles_per_frame;
    double frame_cpu_ms;           /* whole headless frame at 600x900, all threads */
    double frame_noise_ms;         /* its repeat-to-repeat spread (bench_frame_cpu) */
    double peak_rss_mb;
} level_cost;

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

/* CPU seconds per simulated second of physics alone. */
static double time_physics(lava_session *s, double seconds)
{
    double t0 = bench_cpu_now();
    bench_scene_run(s, seconds);
    return (bench_cpu_now() - t0) / seconds;
}

int bench_run_program(char **argv, int argc, double *cpu_s, double *rss_mb)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0)
        return -1;
    if (pid == 0) {
        if (!freopen("/dev/null", "w", stdout))
            _exit(1);
        _exit(lava_app_main(argc, argv));
    }
    int status;
    struct rusage ru;
    if (wait4(pid, &status, 0, &ru) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
        return -1;
    *cpu_s = (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 +
             (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6;
    if (rss_mb)
        *rss_mb = ru.ru_maxrss / 1024.0;
    return 0;
}

int bench_frame_cpu(char **argv, int argc, int frames, int reps_min, int reps_max,
                    double *ms, double *noise_ms, double *rss_mb)
{
    int slot = -1;
    for (int i = 0; i + 1 < argc; i++)
        if (strcmp(argv[i], "--frames") == 0)
            slot = i + 1;
    if (slot < 0 || frames < 1)
        return -1;
    char count[32];
    argv[slot] = count;
    double lo_one = INFINITY, hi_one = 0, lo_many = INFINITY, hi_many = 0, rss = 0;
    for (int r = 0; r < reps_max; r++) {
        double cpu, mb;
        snprintf(count, sizeof count, "1");
        if (bench_run_program(argv, argc, &cpu, NULL) != 0)
            return -1;
        lo_one = fmin(lo_one, cpu);
        hi_one = fmax(hi_one, cpu);
        snprintf(count, sizeof count, "%d", 1 + frames);
        if (bench_run_program(argv, argc, &cpu, &mb) != 0)
            return -1;
        lo_many = fmin(lo_many, cpu);
        hi_many = fmax(hi_many, cpu);
        rss = fmax(rss, mb);
        bench_poll();
        if (r + 1 >= reps_min && r >= 1 &&
            fmax(hi_one - lo_one, hi_many - lo_many) < 0.03 * (lo_many - lo_one))
            break;
    }
    /* Not clamped: a difference within the noise is reported as it is, with the noise. */
    *ms = (lo_many - lo_one) * 1000.0 / frames;
    *noise_ms = fmax(hi_one - lo_one, hi_many - lo_many) * 1000.0 / frames;
    if (rss_mb)
        *rss_mb = rss;
    return 0;
}

/* Whole headless frames at 600x900 of one backend and level. */
static int frame_cost(const char *backend, lava_quality q, int frames, int quick, double *ms,
                      double *noise_ms, double *rss_mb)
{
    char out[] = "/tmp/lavabench-XXXXXX.png";
    int fd = mkstemps(out, 4);
    if (fd < 0)
        return -1;
    close(fd);
    /* Frames from a cold start at 30 per simulated second: each one's cost is its 1/30 s of
       physics, the surface and the rendering, as in a window. */
    char *argv[] = {"lavalamp", "--headless", "--backend", (char *)backend, "--quality",
                    (char *)lava_cli_quality_name(q), "--size", "600x900", "--frames",
                    "1", "--rate", "30", "--output", out, NULL};
    int rc = bench_frame_cpu(argv, 14, frames, 2, quick ? 2 : 4, ms, noise_ms, rss_mb);
    unlink(out);
    return rc;
}

/* Physics and surface per unit from a level's timing (bench_level_timing). */
static void apply_timing(level_cost *r, const bench_level_timing *t)
{
    r->physics_ms_per_sim_s = t->physics_cpu_s / t->physics_sim_s * 1000.0;
    r->surface_ms_per_frame = t->surface_cpu_s / t->surface_frames * 1000.0;
    r->triangles_per_frame = t->triangles / t->surface_frames;
}

/* A level's cost. Its physics and surface come from its long run when one goes on beside
   (long_times_it: applied once the runs are done), else from a timing run of its own here. */
static int measure_level(const char *name, lava_quality q, const bench_config *c,
                         int long_times_it, level_cost *r)
{
    memset(r, 0, sizeof *r);
    const char *level = lava_cli_quality_name(q);
    bench_level_timing t = {0};
    if (!long_times_it) {
        bench_progress("%s %s: warming up %.0f simulated s, physics for %.0f, surface %d frames",
                       name, level, c->warmup, c->physics_time, c->surface_frames);
        if (bench_time_level(c, name, q, &t) != 0 || !t.done) {
            bench_progress("%s %s: skipped: the scene did not run", name, level);
            return -1;
        }
        apply_timing(r, &t);
        bench_poll();
    }

    /* Whole frames: the difference of a long and a one-frame run removes start-up cost. */
    bench_progress("%s %s: %d whole headless frames at 600x900", name, level, c->whole_frames);
    if (frame_cost(name, q, c->whole_frames, c->quick, &r->frame_cpu_ms, &r->frame_noise_ms,
                   &r->peak_rss_mb) != 0) {
        bench_progress("%s %s: the program failed", name, level);
        return -1;
    }
    r->done = 1;
    return 0;
}

/* Physics and surface per simulated second at 30 frames per second: what a level costs. */
static double level_cost_ms(const level_cost *r)
{
    return r->done ? r->physics_ms_per_sim_s + r->surface_ms_per_frame * BENCH_FRAME_RATE : NAN;
}

static FILE *open_csv(const bench_config *c, const char *file)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", c->out_dir, file);
    FILE *f = fopen(path, "w");
    if (!f)
        bench_progress("%s: %s", path, strerror(errno));
    return f;
}

static uint64_t scene_substeps(lava_session *s)
{
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    if (s->plugin.backend.get_stats)
        s->plugin.backend.get_stats(s->sim, &st);
    return st.substeps;
}

/* The particles backend's cost per particle as N grows (the cell list should keep it flat). */
static void particles_scaling(const bench_config *c)
{
    const int counts[] = {250, 1000, 4000, 16000};
    double seconds = c->quick ? 0.5 : 2.0;
    FILE *csv = open_csv(c, "particles_scaling.csv");
    if (!csv)
        return;
    printf("\nparticles: physics cost against particle count (%.1f simulated s each)\n", seconds);
    printf("  %8s %14s %15s %21s %20s\n", "N", "ms/sim s", "substeps/step",
           "us/particle/substep", "particle-substeps/s");
    fprintf(csv, "particles,ms_per_sim_s,substeps_per_step,us_per_particle_substep,"
                 "particle_substeps_per_s\n");
    for (size_t i = 0; i < sizeof counts / sizeof counts[0]; i++) {
        bench_set set = {"particles", counts[i]};
        lava_session s;
        char err[8192];
        if (bench_scene_open(&s, "particles", LAVA_QUALITY_BACKEND_DEFAULT,
                             &set, 1, BENCH_SEED, err, sizeof err) != 0) {
            bench_progress("particles scaling: %s", err);
            break;
        }
        bench_poll();
        bench_progress("particles: N = %d", counts[i]);
        bench_scene_run(&s, c->quick ? 1.0 : 5.0);
        /* Per substep the integrator really took: more particles weigh less each, so the
           stiffness bound asks for more substeps per 1/120 s step. */
        uint64_t before = scene_substeps(&s);
        double per_sim_s = time_physics(&s, seconds);
        double substeps_per_sim_s = (double)(scene_substeps(&s) - before) / seconds;
        if (!(substeps_per_sim_s > 0.0))
            substeps_per_sim_s = 1.0 / LAVA_PHYSICS_STEP;   /* a backend before ABI 1.2 */
        double us = per_sim_s / substeps_per_sim_s / counts[i] * 1e6;
        double per_step = substeps_per_sim_s * LAVA_PHYSICS_STEP;
        printf("  %8d %14.1f %15.2f %21.3f %20.3g\n", counts[i], per_sim_s * 1000, per_step, us,
               1e6 / us);
        fprintf(csv, "%d,%.3f,%.3f,%.5f,%.0f\n", counts[i], per_sim_s * 1000, per_step, us,
                1e6 / us);
        bench_scene_close(&s);
    }
    fclose(csv);
}

/* The mesh backend's cost per step against the number of blobs out of the pool (issue 5),
   with the blob count forced by the backend's `blob_count` parameter. */
static void mesh_blobs(const bench_config *c)
{
    const int blobs[] = {4, 10, 20}, levels[] = {2, 3};
    lava_session probe;
    char err[8192];
    if (bench_scene_open(&probe, "mesh", LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0, BENCH_SEED, err,
                         sizeof err) != 0)
        return;
    int has = lava_params_index(probe.plugin.backend.params, probe.plugin.backend.param_count,
                                "blob_count") >= 0;
    bench_scene_close(&probe);
    if (!has) {
        printf("\nmesh: no blob_count parameter, so no cost-per-blob table\n");
        return;
    }
    FILE *csv = open_csv(c, "mesh_blobs.csv");
    if (!csv)
        return;
    double seconds = c->quick ? 0.5 : 2.0;
    printf("\nmesh: physics cost per 1/120 s step against blobs out of the pool\n");
    printf("  %6s %6s %12s\n", "blobs", "level", "ms/step");
    fprintf(csv, "blobs,level,ms_per_step\n");
    for (size_t l = 0; l < sizeof levels / sizeof levels[0]; l++)
        for (size_t i = 0; i < sizeof blobs / sizeof blobs[0]; i++) {
            bench_set sets[] = {{"blob_count", blobs[i]}, {"blobs", blobs[i]},
                                {"level", levels[l]}};
            lava_session s;
            if (bench_scene_open(&s, "mesh", LAVA_QUALITY_BACKEND_DEFAULT,
                                 sets, 3, BENCH_SEED, err, sizeof err) != 0) {
                bench_progress("mesh blobs: %s", err);
                continue;
            }
            bench_poll();
            bench_progress("mesh: %d blobs at level %d", blobs[i], levels[l]);
            bench_scene_run(&s, c->quick ? 2.0 : 10.0);
            double ms = time_physics(&s, seconds) * 1000.0 * LAVA_PHYSICS_STEP;
            printf("  %6d %6d %12.3f\n", blobs[i], levels[l], ms);
            fprintf(csv, "%d,%d,%.4f\n", blobs[i], levels[l], ms);
            bench_scene_close(&s);
        }
    fclose(csv);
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

int bench_ultra_runs(const char *backend)
{
    /* A default of ultra takes its second run, ultra's, for the noise floor. */
    return strcmp(backend, "mesh") == 0 && bench_default_level(backend) != LAVA_QUALITY_ULTRA
               ? 1 : 2;
}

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

/* The cheapest level within LONGRUN_GOAL of ultra's long-run statistics, or -1. */
static int best_level(const level_cost *cost, const bench_accuracy *acc)
{
    int best = -1;
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
        if (cost[q].done && acc[q].done && (q == LAVA_QUALITY_ULTRA ||
                                            acc[q].err_longrun <= LONGRUN_GOAL) &&
            (best < 0 || level_cost_ms(&cost[q]) < level_cost_ms(&cost[best])))
            best = q;
    return best;
}

/* ---- Sections, and what earlier runs left in the output folder ---------------------------- */

static const char *const section_names[] = {"backends", "long", "convergence", "surface",
                                            "scaling", "mesh", "demand", "plot"};
#define SECTION_COUNT ((int)(sizeof section_names / sizeof section_names[0]))

static int parse_sections(const char *list, unsigned *out)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", list);
    unsigned m = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok;
         tok = strtok_r(NULL, ",", &save)) {
        int found = strcmp(tok, "costs") == 0 ? 0 : -1;
        for (int i = 0; i < SECTION_COUNT; i++)
            if (strcmp(tok, section_names[i]) == 0)
                found = i;
        if (strcmp(tok, "all") == 0)
            m |= BENCH_ALL;
        else if (found < 0)
            return -1;
        else
            m |= 1u << found;
    }
    *out = m;
    return m ? 0 : -1;
}

/* When and how each section last ran into this folder (runs.csv): the doc says so, and the
   plan uses the wall time it took. */
typedef struct section_run {
    char run[8];          /* quick or full; empty: never */
    char date[16];
    char backends[160];   /* "all" or the --backend list */
    double wall_s, long_run_s;
} section_run;

/* The fields of one CSV line, split at commas in place; their count. */
static int split_csv(char *line, char **f, int max)
{
    int n = 0;
    line[strcspn(line, "\r\n")] = '\0';
    for (char *p = line; n < max;) {
        f[n++] = p;
        char *comma = strchr(p, ',');
        if (!comma)
            break;
        *comma = '\0';
        p = comma + 1;
    }
    return n;
}

static int column(char **head, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(head[i], name) == 0)
            return i;
    return -1;
}

/* A number from a row by column name; NAN when the column or the value is missing. */
static double field(char **head, int nh, char **f, int n, const char *name)
{
    int i = column(head, nh, name);
    return i >= 0 && i < n && f[i][0] ? atof(f[i]) : NAN;
}

static FILE *open_earlier(const bench_config *c, const char *file, char *head, size_t size,
                          char **cols, int *ncols)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", c->out_dir, file);
    FILE *f = fopen(path, "r");
    if (f && !fgets(head, (int)size, f)) {
        fclose(f);
        f = NULL;
    }
    if (f)
        *ncols = split_csv(head, cols, 64);
    return f;
}

static int backend_index(char names[][64], int n, const char *name)
{
    for (int b = 0; b < n; b++)
        if (strcmp(names[b], name) == 0)
            return b;
    return -1;
}

static void load_quality(const bench_config *c, char names[][64], int n,
                         level_cost cost[][LAVA_QUALITY_COUNT],
                         bench_accuracy acc[][LAVA_QUALITY_COUNT], bench_accuracy *noise)
{
    char head[4096], line[4096], *h[64], *f[64];
    int nh = 0;
    FILE *in = open_earlier(c, "quality.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        int b = nf > 2 ? backend_index(names, n, f[0]) : -1, q = -1;
        for (int k = 0; b >= 0 && k < LAVA_QUALITY_COUNT; k++)
            if (strcmp(f[1], lava_cli_quality_name((lava_quality)k)) == 0)
                q = k;
        /* The noise floor's row is LEVEL-seedN, LEVEL the backend's default: an earlier
           default's row says nothing of this one. */
        const char *seed = b >= 0 ? strstr(f[1], "-seed") : NULL;
        const char *def = b >= 0 ? lava_cli_quality_name(bench_default_level(names[b])) : "";
        int is_noise = seed && (size_t)(seed - f[1]) == strlen(def) &&
                       strncmp(f[1], def, strlen(def)) == 0;
        if (q < 0 && !is_noise)
            continue;
#define F(name) field(h, nh, f, nf, name)
        if (q >= 0 && isfinite(F("physics_ms_per_sim_s"))) {
            level_cost *r = &cost[b][q];
            r->done = 1;
            r->physics_ms_per_sim_s = F("physics_ms_per_sim_s");
            r->surface_ms_per_frame = F("surface_ms_per_frame");
            r->triangles_per_frame = F("triangles_per_frame");
            r->frame_cpu_ms = F("frame_cpu_ms");
            r->frame_noise_ms = F("frame_noise_ms");
            r->peak_rss_mb = F("peak_rss_mb");
        }
        bench_accuracy *a = is_noise ? &noise[b] : &acc[b][q];
        if (isfinite(F("mean_height_cm"))) {
            a->done = 1;
            a->mean_height = F("mean_height_cm");
            a->w1_height = F("w1_height_cm");
            a->err_height = F("err_height");
            a->mean_blobs = F("mean_blobs");
            a->err_blobs = F("err_blobs");
            a->mean_rise = F("mean_rise_cm_s");
            a->w1_rise = F("w1_rise_cm_s");
            a->err_rise = F("err_rise");
            a->mean_fall = F("mean_fall_cm_s");
            a->w1_fall = F("w1_fall_cm_s");
            a->err_fall = F("err_fall");
            a->err_longrun = F("err_longrun");
            a->volume_ratio = F("volume_ratio");
            a->outside_glass = (uint64_t)fmax(0, F("outside_glass"));
            a->non_finite = (uint64_t)fmax(0, F("non_finite"));
            a->cpu_s = F("long_cpu_s");
            a->long_run = F("long_run_s");
            a->samples = F("samples");
        }
#undef F
    }
    if (in)
        fclose(in);
}

static void load_convergence(const bench_config *c, char names[][64], int n,
                             bench_convergence *conv)
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0;
    FILE *in = open_earlier(c, "convergence.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        int b = nf > 5 ? backend_index(names, n, f[0]) : -1;
        if (b < 0 || conv[b].count >= 8)
            continue;
        bench_convergence *cv = &conv[b];
        snprintf(cv->knob, sizeof cv->knob, "%s", f[1]);
        cv->step[cv->count] = field(h, nh, f, nf, "step_s");
        cv->rms[cv->count] = field(h, nh, f, nf, "rms_cm");
        cv->order[cv->count] = field(h, nh, f, nf, "order");
        cv->finest = field(h, nh, f, nf, "reference_step_s");
        cv->count++;
    }
    if (in)
        fclose(in);
}

static int load_balls(const bench_config *c, bench_ball_error *ball, int max)
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0, n = 0;
    FILE *in = open_earlier(c, "surface_ball.csv", head, sizeof head, h, &nh);
    while (in && n < max && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        if (nf < 4)
            continue;
        ball[n++] = (bench_ball_error){field(h, nh, f, nf, "cell_cm"),
                                       field(h, nh, f, nf, "volume_error"),
                                       field(h, nh, f, nf, "hausdorff_cm"),
                                       (uint32_t)fmax(0, field(h, nh, f, nf, "triangles"))};
    }
    if (in)
        fclose(in);
    return n;
}

static void load_runs(const bench_config *c, section_run *runs)
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0;
    FILE *in = open_earlier(c, "runs.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        for (int i = 0; i < SECTION_COUNT && nf >= 6; i++)
            if (strcmp(f[0], section_names[i]) == 0) {
                snprintf(runs[i].run, sizeof runs[i].run, "%s", f[1]);
                snprintf(runs[i].date, sizeof runs[i].date, "%s", f[2]);
                snprintf(runs[i].backends, sizeof runs[i].backends, "%s", f[5]);
                runs[i].wall_s = atof(f[3]);
                runs[i].long_run_s = atof(f[4]);
            }
    }
    if (in)
        fclose(in);
}

static void save_runs(const bench_config *c, const section_run *runs)
{
    FILE *o = open_csv(c, "runs.csv");
    if (!o)
        return;
    fprintf(o, "section,run,date,wall_s,long_run_s,backends\n");
    for (int i = 0; i < SECTION_COUNT; i++)
        if (runs[i].run[0])
            fprintf(o, "%s,%s,%s,%.1f,%.0f,%s\n", section_names[i], runs[i].run, runs[i].date,
                    runs[i].wall_s, runs[i].long_run_s, runs[i].backends);
    fclose(o);
}

/* ---- The plan: what the run will cost, from what the last run measured ------------------ */

#define STARTUP_CPU_S 0.08    /* the program's start-up, per child run */

static double wall_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* Expected CPU ms per simulated second of a level's long run: what its last long run took,
   else its physics plus the sampling, else a guess by level. */
static double long_estimate(const level_cost *r, const bench_accuracy *a, int q)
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
static double level_estimate(const bench_config *c, const level_cost *r)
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
    double section_s[SECTION_COUNT];   /* the parent's own sections */
    double serial_s;                   /* their sum */
    int tasks;
    double task_cpu_s, longest_s;      /* the accuracy runs */
    double total_s;                    /* wall, everything on `jobs` processes */
} plan;

static void make_plan(const bench_config *c, int n, const int *selected, char names[][64],
                      level_cost cost[][LAVA_QUALITY_COUNT],
                      const double long_ms[][LAVA_QUALITY_COUNT], const double *conv_ms,
                      const section_run *runs, plan *p)
{
    static const double fallback_quick[] = {0, 0, 0, 1, 8, 4, 20, 2},
                        fallback_full[] = {0, 0, 0, 1, 25, 10, 60, 2};
    memset(p, 0, sizeof *p);
    int any_particles = 0, any_mesh = 0;
    for (int b = 0; b < n; b++) {
        if (!selected[b])
            continue;
        any_particles |= strcmp(names[b], "particles") == 0;
        any_mesh |= strcmp(names[b], "mesh") == 0;
        for (int q = 0; q < LAVA_QUALITY_COUNT && (c->sections & BENCH_COSTS); q++)
            p->section_s[0] += level_estimate(c, &cost[b][q]);
    }
    for (int i = 3; i < SECTION_COUNT; i++) {
        if (!(c->sections & (1u << i)) || (i == 4 && !any_particles) || (i == 5 && !any_mesh))
            continue;
        const char *mode = c->quick ? "quick" : "full";
        p->section_s[i] = strcmp(runs[i].run, mode) == 0 && runs[i].wall_s > 0
                              ? runs[i].wall_s
                              : (c->quick ? fallback_quick : fallback_full)[i];
    }
    for (int i = 0; i < SECTION_COUNT; i++)
        p->serial_s += p->section_s[i];
    double w[256];
    p->tasks = bench_accuracy_tasks(c, names, n, selected, long_ms, conv_ms, w, 256);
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
    for (int i = 0; i < SECTION_COUNT; i++)
        if (p->section_s[i] > 0)
            bench_progress("  %-12s %6.0f s (in this process)", section_names[i],
                           p->section_s[i]);
    if (p->tasks)
        bench_progress("  %d accuracy runs (long, convergence): %.0f s CPU in all, the longest "
                       "%.0f s, %d at a time (%d while this process measures)",
                       p->tasks, p->task_cpu_s, p->longest_s, c->jobs,
                       c->jobs > 1 ? c->jobs - 1 : 0);
    bench_progress("  about %.1f min wall on %d idle cores", p->total_s / 60.0, c->jobs);
}

/* ---- Output ---------------------------------------------------------------------------------- */

/* ", the cost" as "1/N of ultra's", or "n/a". */
static double ultra_ratio(const level_cost *cost, int q)
{
    return level_cost_ms(&cost[LAVA_QUALITY_ULTRA]) / level_cost_ms(&cost[q]);
}

/* The goal for the note, per backend: one line of prose about the default and the pick. */
static void goal_verdict(char *out, size_t size, const level_cost *cost,
                         const bench_accuracy *acc, int def)
{
    const bench_accuracy *d = &acc[def];
    double ratio = ultra_ratio(cost, def);
    if (!d->done || !isfinite(ratio)) {
        snprintf(out, size, "not measured");
        return;
    }
    int near = d->err_longrun <= LONGRUN_GOAL, cheap = ratio >= COST_GOAL;
    snprintf(out, size, "%s%s%s%s", near && cheap ? "**met**" : "**not met**",
             near ? "" : ": error over 10%", !near && !cheap ? " and" : !cheap ? ":" : "",
             cheap ? "" : " cost over 1/20");
}

static void provenance(FILE *md, const section_run *runs, unsigned sections_with_figures,
                       char names[][64], int n, bench_accuracy acc[][LAVA_QUALITY_COUNT])
{
    const section_run *base = &runs[0];
    /* The long runs' length, per backend when an --only rerun left them unequal. */
    char lengths[BENCH_MAX_BACKENDS * 80] = "";
    double first = acc[0][LAVA_QUALITY_ULTRA].long_run;
    int mixed = 0;
    for (int b = 1; b < n; b++)
        mixed |= acc[b][LAVA_QUALITY_ULTRA].long_run != first;
    if (!mixed)
        snprintf(lengths, sizeof lengths, "%.0f simulated s", first);
    for (int b = 0; mixed && b < n; b++) {
        size_t used = strlen(lengths);
        snprintf(lengths + used, sizeof lengths - used, "%s%.40s %.0f s", b ? ", " : "",
                 names[b], acc[b][LAVA_QUALITY_ULTRA].long_run);
    }
    int quick = strcmp(runs[1].run, "quick") == 0 && runs[1].long_run_s == 30.0;
    fprintf(md, "Figures from a %s run (`%s`) on %s, seed %d, default theme; long runs of %s "
                "(the first %s not counted). Timings are CPU time: compare ratios within "
                "one run.",
            base->run[0] ? base->run : "?",
            strcmp(base->run, "quick") == 0 ? "make bench BENCH=quick" : "make bench",
            base->date[0] ? base->date : "?", BENCH_SEED, lengths, quick ? "10 s" : "15%");
    int differs = 0;
    for (int i = 0; i < SECTION_COUNT; i++)
        if ((sections_with_figures & (1u << i)) && runs[i].run[0] &&
            (strcmp(runs[i].run, base->run) || strcmp(runs[i].date, base->date) ||
             strcmp(runs[i].backends, "all")))
            differs = 1;
    if (differs) {
        fprintf(md, " Sections rerun apart (`--only`; run, date, backends):");
        const char *sep = " ";
        for (int i = 0; i < SECTION_COUNT; i++)
            if ((sections_with_figures & (1u << i)) && runs[i].run[0]) {
                fprintf(md, "%s%s %s %s (%s)", sep, section_names[i], runs[i].run,
                        runs[i].date, runs[i].backends);
                sep = "; ";
            }
        fprintf(md, ".");
    }
    fprintf(md, "\n\n");
}

/* The generated markdown: the quality table, the pick, convergence and surface error. */
static void write_markdown(FILE *md, char names[][64], int n,
                           level_cost cost[][LAVA_QUALITY_COUNT],
                           bench_accuracy acc[][LAVA_QUALITY_COUNT], const bench_accuracy *noise,
                           const bench_convergence *conv, const bench_ball_error *ball,
                           int balls, const section_run *runs)
{
    provenance(md, runs, BENCH_COSTS | BENCH_LONG | BENCH_CONV | BENCH_SURFACE, names, n, acc);
    fprintf(md, "| backend | level | physics ms/sim s | surface ms/frame | cost ms/sim s | "
                "x ultra | frame CPU ms | peak MB | height W1 | blobs | rise W1 | fall W1 | "
                "long-run error | wax volume | outside, non-finite |\n");
    fprintf(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            const level_cost *r = &cost[b][q];
            const bench_accuracy *a = &acc[b][q];
            char volume[32] = "n/a (2D)";
            if (isfinite(a->volume_ratio))
                snprintf(volume, sizeof volume, "%.3f", a->volume_ratio);
            fprintf(md, "| %s | %s%s | %.1f | %.2f | %.1f | 1/%.1f | %.1f | %.0f | %.1f%% | "
                        "%.1f (%.1f%%) | %.1f%% | %.1f%% | **%.1f%%** | %s | %llu, %llu |\n",
                    names[b], lava_cli_quality_name((lava_quality)q),
                    q == (int)bench_default_level(names[b]) ? " (default)" : "",
                    r->physics_ms_per_sim_s,
                    r->surface_ms_per_frame, level_cost_ms(r), ultra_ratio(cost[b], q),
                    r->frame_cpu_ms, r->peak_rss_mb, 100 * a->err_height, a->mean_blobs,
                    100 * a->err_blobs, 100 * a->err_rise, 100 * a->err_fall,
                    100 * a->err_longrun, volume, (unsigned long long)a->outside_glass,
                    (unsigned long long)a->non_finite);
        }
    /* The pooled comparison's spread against one run's: sqrt(1/N + 1/U) against sqrt(2). */
    fprintf(md, "\nThe default level's row pools %d runs (seeds %d to %d), ultra's two (seeds %d "
                "and %d)", BENCH_DEFAULT_SEEDS, BENCH_SEED, BENCH_SEED + BENCH_DEFAULT_SEEDS - 1,
            BENCH_SEED, BENCH_SEED + 1);
    for (int b = 0; b < n; b++)
        if (bench_ultra_runs(names[b]) == 1)
            fprintf(md, "; %s's ultra is one run (seed %d)", names[b], BENCH_SEED);
    fprintf(md, ". Noise floor (one run of the default level, seed %d, against another, seed %d, "
                "same measures; the pooled comparison's noise is about %.1f of it, %.1f with one "
                "ultra run):", BENCH_SEED + 1, BENCH_SEED,
            sqrt((1.0 / BENCH_DEFAULT_SEEDS + 0.5) / 2.0),
            sqrt((1.0 / BENCH_DEFAULT_SEEDS + 1.0) / 2.0));
    for (int b = 0; b < n; b++)
        fprintf(md, " %s %.1f%%%s", names[b], 100 * noise[b].err_longrun, b + 1 < n ? ";" : ".");
    fprintf(md, "\n\nEach backend's default level against the goal (within %.0f%% of ultra's "
                "long-run statistics at no more than 1/%.0f of its cost), and its best trade "
                "(the cheapest level within %.0f%% of ultra):\n\n"
                "| backend | default | its error | noise floor | its cost | goal | best "
                "trade | its error | its cost |\n|---|---|---:|---:|---:|---|---|---:|---:|\n",
            100 * LONGRUN_GOAL, COST_GOAL, 100 * LONGRUN_GOAL);
    for (int b = 0; b < n; b++) {
        int best = best_level(cost[b], acc[b]), def = (int)bench_default_level(names[b]);
        char verdict[96];
        goal_verdict(verdict, sizeof verdict, cost[b], acc[b], def);
        fprintf(md, "| %s | %s | %.1f%% | %.1f%% | 1/%.1f of ultra's | %s | %s | ", names[b],
                lava_cli_quality_name((lava_quality)def), 100 * acc[b][def].err_longrun,
                100 * noise[b].err_longrun, ultra_ratio(cost[b], def), verdict,
                best >= 0 ? lava_cli_quality_name((lava_quality)best) : "none");
        if (best >= 0)
            fprintf(md, "%.1f%% | 1/%.1f |\n", 100 * acc[b][best].err_longrun,
                    ultra_ratio(cost[b], best));
        else
            fprintf(md, " | |\n");
    }
    fprintf(md, "\n![error against cost](../bench/results/pareto.png)\n\n");
    fprintf(md, "Trajectory error after 1 s from one warmed-up state, against a step four "
                "times finer than the finest shown (RMS of the distance to the nearest point "
                "of the other run, both ways), "
                "and the observed order:\n\n| backend | knob | step s | RMS cm | order |\n"
                "|---|---|---:|---:|---:|\n");
    for (int b = 0; b < n; b++)
        for (int k = 0; k < conv[b].count; k++)
            fprintf(md, "| %s | %s | %.3g | %.3g | %.2f |\n", names[b], conv[b].knob,
                    conv[b].step[k], conv[b].rms[k], conv[b].order[k]);
    fprintf(md, "\nOne analytic ball (support 2 cm, iso radius %.3f cm) against grid cell:\n\n"
                "| cell cm | volume error | Hausdorff cm | Hausdorff / cell | triangles |\n"
                "|---:|---:|---:|---:|---:|\n",
            lava_surface_iso_radius(2.0, LAVA_SURFACE_DEFAULT_THRESHOLD, 1.0));
    for (int i = 0; i < balls; i++)
        fprintf(md, "| %.3g | %+.3f%% | %.4f | %.3f | %u |\n", ball[i].cell,
                100 * ball[i].volume_error, ball[i].hausdorff, ball[i].hausdorff / ball[i].cell,
                ball[i].triangles);
}

/* Replaces the generated section of the doc (between the markers) with the markdown. */
static int update_doc(const char *doc, const char *generated)
{
    FILE *f = fopen(doc, "r");
    if (!f) {
        bench_progress("%s: %s", doc, strerror(errno));
        return -1;
    }
    static char text[1 << 20];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    char *begin = strstr(text, DOC_BEGIN), *end = begin ? strstr(begin, DOC_END) : NULL;
    if (!begin || !end) {
        bench_progress("%s: no generated section (%s ... %s)", doc, DOC_BEGIN, DOC_END);
        return -1;
    }
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp", doc);
    FILE *o = fopen(tmp, "w");
    if (!o)
        return -1;
    fwrite(text, 1, (size_t)(begin - text) + strlen(DOC_BEGIN), o);
    fprintf(o, "\n%s", generated);
    fputs(end, o);
    if (fclose(o) != 0 || rename(tmp, doc) != 0)
        return -1;
    return 0;
}

/* A number for a CSV, empty when it was not measured. */
static void num(FILE *f, int ok, const char *fmt, double v)
{
    fputc(',', f);
    if (ok && isfinite(v))
        fprintf(f, fmt, v);
}

static void write_quality_row(FILE *f, const char *backend, const char *level,
                              const level_cost *r, const bench_accuracy *a)
{
    fprintf(f, "%s,%s", backend, level);
    int c = r && r->done, l = a->done;
    num(f, c, "%.3f", c ? r->physics_ms_per_sim_s : 0);
    num(f, c, "%.4f", c ? r->surface_ms_per_frame : 0);
    num(f, c, "%.3f", c ? level_cost_ms(r) : 0);
    num(f, c, "%.3f", c ? r->frame_cpu_ms : 0);
    num(f, c, "%.3f", c ? r->frame_noise_ms : 0);
    num(f, c, "%.2f", c ? r->peak_rss_mb : 0);
    num(f, c, "%.0f", c ? r->triangles_per_frame : 0);
    const double v[] = {a->mean_height, a->w1_height, a->err_height, a->mean_blobs,
                        a->err_blobs, a->mean_rise, a->w1_rise, a->err_rise, a->mean_fall,
                        a->w1_fall, a->err_fall, a->err_longrun, a->volume_ratio,
                        (double)a->outside_glass, (double)a->non_finite, a->cpu_s,
                        a->long_run, a->samples};
    const char *fmt[] = {"%.4f", "%.4f", "%.5f", "%.3f", "%.5f", "%.4f", "%.4f", "%.5f",
                         "%.4f", "%.4f", "%.5f", "%.5f", "%.4f", "%.0f", "%.0f", "%.1f",
                         "%.0f", "%.0f"};
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        num(f, l, fmt[i], v[i]);
    fputc('\n', f);
}

static void print_costs(const bench_config *c, char names[][64], int n,
                        level_cost cost[][LAVA_QUALITY_COUNT])
{
    /* The table every earlier run printed: each backend at its default level. */
    FILE *csv = open_csv(c, "backends.csv");
    if (!csv)
        return;
    fprintf(csv, "backend,level,physics_ms_per_sim_s,surface_ms_per_frame,triangles_per_frame,"
                 "frame_cpu_ms,frame_noise_ms,peak_rss_mb\n");
    printf("\nbackends at their default levels, seed %d, after %.0f simulated s (%s run)\n",
           BENCH_SEED, c->warmup, c->quick ? "quick" : "full");
    printf("  %-10s %-7s %16s %14s %12s %14s %16s %10s\n", "backend", "level",
           "physics ms/sim s", "surface ms/fr", "triangles", "surface tri/s", "frame CPU ms",
           "peak MB");
    int particles = -1;
    for (int b = 0; b < n; b++) {
        const char *level = lava_cli_quality_name(bench_default_level(names[b]));
        const level_cost *r = &cost[b][bench_default_level(names[b])];
        if (strcmp(names[b], "particles") == 0)
            particles = b;
        /* Triangles the surface makes per second of its own CPU time. */
        double tri_rate = r->surface_ms_per_frame > 0.0
                              ? r->triangles_per_frame / (r->surface_ms_per_frame / 1000.0) : 0.0;
        printf("  %-10s %-7s %16.1f %14.2f %12.0f %14.3g %9.2f +-%5.2f %10.1f\n", names[b],
               level, r->physics_ms_per_sim_s, r->surface_ms_per_frame, r->triangles_per_frame,
               tri_rate, r->frame_cpu_ms, r->frame_noise_ms, r->peak_rss_mb);
        fprintf(csv, "%s,%s,%.3f,%.4f,%.0f,%.4f,%.4f,%.2f\n", names[b], level,
                r->physics_ms_per_sim_s,
                r->surface_ms_per_frame, r->triangles_per_frame, r->frame_cpu_ms,
                r->frame_noise_ms, r->peak_rss_mb);
    }
    fclose(csv);
    const level_cost *pc =
        particles >= 0 ? &cost[particles][bench_default_level("particles")] : NULL;
    for (int b = 0; pc && pc->done && b < n; b++)
        if (b != particles) {
            const level_cost *r = &cost[b][bench_default_level(names[b])];
            printf("  %s / particles: physics %.3f, whole frame %.3f\n", names[b],
                   r->physics_ms_per_sim_s / pc->physics_ms_per_sim_s,
                   r->frame_cpu_ms / pc->frame_cpu_ms);
        }
}

/* Every level: cost and error against ultra; quality.csv; the pick and the goal. */
static void print_quality(const bench_config *c, char names[][64], int n,
                          level_cost cost[][LAVA_QUALITY_COUNT],
                          bench_accuracy acc[][LAVA_QUALITY_COUNT], const bench_accuracy *noise)
{
    FILE *q_csv = open_csv(c, "quality.csv");
    if (!q_csv)
        return;
    fprintf(q_csv, "backend,level,physics_ms_per_sim_s,surface_ms_per_frame,cost_ms_per_sim_s,"
                   "frame_cpu_ms,frame_noise_ms,peak_rss_mb,triangles_per_frame,"
                   "mean_height_cm,w1_height_cm,err_height,mean_blobs,err_blobs,mean_rise_cm_s,"
                   "w1_rise_cm_s,err_rise,mean_fall_cm_s,w1_fall_cm_s,err_fall,err_longrun,"
                   "volume_ratio,outside_glass,non_finite,long_cpu_s,long_run_s,samples\n");
    printf("\nquality levels: cost, and long-run statistics against ultra over %.0f simulated "
           "s\n  %-10s %-7s %12s %10s %9s %8s %8s %8s %8s %9s %8s %s\n", c->long_run, "backend",
           "level", "cost ms/s", "x ultra", "frame ms", "height", "blobs", "rise", "fall",
           "long-run", "volume", "invariants");
    int worst_invariants = 0;
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            const level_cost *r = &cost[b][q];
            const bench_accuracy *a = &acc[b][q];
            if (a->outside_glass || a->non_finite)
                worst_invariants = 1;
            printf("  %-10s %-7s %12.1f %10.1f %9.1f %7.1f%% %7.1f%% %7.1f%% %7.1f%% %8.1f%% "
                   "%8.3f %llu,%llu\n", names[b], lava_cli_quality_name((lava_quality)q),
                   level_cost_ms(r), ultra_ratio(cost[b], q), r->frame_cpu_ms,
                   100 * a->err_height, 100 * a->err_blobs, 100 * a->err_rise,
                   100 * a->err_fall, 100 * a->err_longrun, a->volume_ratio,
                   (unsigned long long)a->outside_glass, (unsigned long long)a->non_finite);
            write_quality_row(q_csv, names[b], lava_cli_quality_name((lava_quality)q), r, a);
        }
    for (int b = 0; b < n; b++) {
        char level[64];
        snprintf(level, sizeof level, "%s-seed%d",
                 lava_cli_quality_name(bench_default_level(names[b])), BENCH_SEED + 1);
        write_quality_row(q_csv, names[b], level, NULL, &noise[b]);
    }
    fclose(q_csv);
    printf("  (height, rise, fall: Wasserstein-1 over ultra's mean; blobs: relative error of "
           "the mean count;\n   long-run: the largest of the four; volume: enclosed surface "
           "/ wax volume; invariants: outside glass, non-finite)\n");
    printf("\neach backend's default against the goal: within %.0f%% of ultra's long-run "
           "statistics at no more than 1/%.0f of its cost\n", 100 * LONGRUN_GOAL, COST_GOAL);
    for (int b = 0; b < n; b++) {
        int best = best_level(cost[b], acc[b]), def = (int)bench_default_level(names[b]);
        char verdict[96];
        goal_verdict(verdict, sizeof verdict, cost[b], acc[b], def);
        for (char *s = strchr(verdict, '*'); s; s = strchr(verdict, '*'))
            memmove(s, s + 1, strlen(s));
        printf("  %-10s default %s %.1f%% from ultra (noise floor %.1f%%) at 1/%.1f of its "
               "cost: goal %s; best trade %s", names[b], lava_cli_quality_name((lava_quality)def),
               100 * acc[b][def].err_longrun, 100 * noise[b].err_longrun,
               ultra_ratio(cost[b], def), verdict,
               best >= 0 ? lava_cli_quality_name((lava_quality)best) : "none");
        if (best >= 0)
            printf(" (%.1f%%, 1/%.1f)%s", 100 * acc[b][best].err_longrun,
                   ultra_ratio(cost[b], best),
                   best != def ? "  <- differs from the default" : "");
        printf("\n");
    }
    if (worst_invariants)
        printf("  INVARIANTS VIOLATED: see the invariants column\n");
}

static void print_convergence(const bench_config *c, char names[][64], int n,
                              const bench_convergence *conv)
{
    FILE *cv_csv = open_csv(c, "convergence.csv");
    if (!cv_csv)
        return;
    fprintf(cv_csv, "backend,knob,step_s,rms_cm,order,reference_step_s\n");
    printf("\ntrajectory error after %.0f s from one state against a 4x finer step\n", 1.0);
    for (int b = 0; b < n; b++)
        for (int k = 0; k < conv[b].count; k++) {
            printf("  %-10s %-10s step %-10.3g RMS %-12.4g order %.2f\n", names[b],
                   conv[b].knob, conv[b].step[k], conv[b].rms[k], conv[b].order[k]);
            fprintf(cv_csv, "%s,%s,%.6g,%.6g,%.4f,%.6g\n", names[b], conv[b].knob,
                    conv[b].step[k], conv[b].rms[k], conv[b].order[k], conv[b].finest);
        }
    fclose(cv_csv);
}

static void print_balls(const bench_config *c, const bench_ball_error *ball, int balls)
{
    FILE *ball_csv = open_csv(c, "surface_ball.csv");
    if (!ball_csv)
        return;
    fprintf(ball_csv, "cell_cm,volume_error,hausdorff_cm,triangles\n");
    printf("\nsurface: one analytic ball against grid cell\n");
    for (int i = 0; i < balls; i++) {
        printf("  cell %-6.3g volume %+8.3f%%  Hausdorff %.4f cm (%.3f cells)  %u "
               "triangles\n", ball[i].cell, 100 * ball[i].volume_error, ball[i].hausdorff,
               ball[i].hausdorff / ball[i].cell, ball[i].triangles);
        fprintf(ball_csv, "%.4g,%.6f,%.6f,%u\n", ball[i].cell, ball[i].volume_error,
                ball[i].hausdorff, ball[i].triangles);
    }
    fclose(ball_csv);
}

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
                    "sections: backends long convergence surface scaling mesh demand plot "
                    "(default: all)\n", argv0);
}

int main(int argc, char **argv)
{
    bench_config c = {0, 2, BENCH_ALL, 30.0, 20.0, 60, 60, 600.0, 90.0, 0.25, 5,
                      "bench/results", NULL};
    double long_run = 0;   /* --long: another length of the long runs, simulated s */
    const char *only_backends = NULL;
    int plan_only = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            c.quick = 1;
        else if (strcmp(argv[i], "--plan") == 0)
            plan_only = 1;
        else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc)
            c.out_dir = argv[++i];
        else if (strcmp(argv[i], "--doc") == 0 && i + 1 < argc)
            c.doc = argv[++i];
        else if (strcmp(argv[i], "--jobs") == 0 && i + 1 < argc && atoi(argv[i + 1]) > 0)
            c.jobs = atoi(argv[++i]);
        else if (strcmp(argv[i], "--long") == 0 && i + 1 < argc && atof(argv[i + 1]) >= 10)
            long_run = atof(argv[++i]);
        else if (strcmp(argv[i], "--only") == 0 && i + 1 < argc) {
            if (parse_sections(argv[++i], &c.sections) != 0) {
                fprintf(stderr, "%s: --only %s: unknown section\n", argv[0], argv[i]);
                usage(argv[0]);
                return 2;
            }
        } else if (strcmp(argv[i], "--backend") == 0 && i + 1 < argc)
            only_backends = argv[++i];
        else {
            usage(argv[0]);
            return 2;
        }
    }
    if (c.quick) {
        c.warmup = 5.0;
        c.physics_time = 2.0;
        c.surface_frames = 10;
        c.whole_frames = 15;
        c.long_run = 30.0;
        c.long_skip = 10.0;
        c.halvings = 3;
    }
    if (long_run > 0) {
        c.long_run = long_run;
        c.long_skip = 0.15 * long_run;   /* as 90 s of the full 600 */
        if (c.quick && long_run == 30.0)
            c.long_skip = 10.0;
    }
    mkdir(c.out_dir, 0755);

    char names[BENCH_MAX_BACKENDS][64];
    memset(names, 0, sizeof names);
    lava_plugin_list(NULL, collect, NULL, names);
    int n = 0;
    while (n < BENCH_MAX_BACKENDS && names[n][0])
        n++;
    int selected[BENCH_MAX_BACKENDS] = {0};
    for (int b = 0; b < n; b++)
        selected[b] = only_backends == NULL;
    if (only_backends) {
        char buf[512];
        snprintf(buf, sizeof buf, "%s", only_backends);
        for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok;
             tok = strtok_r(NULL, ",", &save)) {
            int b = backend_index(names, n, tok);
            if (b < 0) {
                fprintf(stderr, "%s: --backend %s: no such backend\n", argv[0], tok);
                return 2;
            }
            selected[b] = 1;
        }
    }
    int any_particles = 0, any_mesh = 0;
    for (int b = 0; b < n; b++) {
        any_particles |= selected[b] && strcmp(names[b], "particles") == 0;
        any_mesh |= selected[b] && strcmp(names[b], "mesh") == 0;
    }

    /* What earlier runs left here: the sections not rerun keep their figures, and the plan
       (and the order of the accuracy runs) comes from what each part cost last time. */
    static level_cost cost[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    static bench_accuracy acc[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    static bench_accuracy noise[BENCH_MAX_BACKENDS];
    static bench_convergence conv[BENCH_MAX_BACKENDS];
    static section_run runs[SECTION_COUNT];
    bench_ball_error ball[8];
    load_quality(&c, names, n, cost, acc, noise);
    load_convergence(&c, names, n, conv);
    int balls = load_balls(&c, ball, 8);
    load_runs(&c, runs);
    int earlier = cost[0][0].done || acc[0][0].done;
    static double long_ms[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    double conv_ms[BENCH_MAX_BACKENDS];
    for (int b = 0; b < n; b++) {
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
            long_ms[b][q] = long_estimate(&cost[b][q], &acc[b][q], q);
        const level_cost *def = &cost[b][bench_default_level(names[b])];
        conv_ms[b] = def->done ? def->physics_ms_per_sim_s : 30.0;
    }
    plan p;
    make_plan(&c, n, selected, names, cost, long_ms, conv_ms, runs, &p);
    print_plan(&c, &p, earlier);
    if (plan_only)
        return 0;

    double t0 = wall_now(), cpu0 = cpu_all(), walls[SECTION_COUNT] = {0};
    /* The accuracy runs start now, jobs - 1 of them beside this process's own measurements
       (CPU time, so a run on the other core changes them little), then jobs at once. */
    if (c.sections & (BENCH_LONG | BENCH_CONV)) {
        pool = bench_accuracy_start(&c, names, n, selected, long_ms, conv_ms, 1);
        pool_limit = c.jobs - 1;
        pool_owner = getpid();
        bench_poll();
    }
    double ts = wall_now();
    if (c.sections & BENCH_COSTS)
        for (int b = 0; b < n; b++)
            for (int q = 0; q < LAVA_QUALITY_COUNT && selected[b]; q++)
                measure_level(names[b], (lava_quality)q, &c, (c.sections & BENCH_LONG) != 0,
                              &cost[b][q]);
    walls[0] = wall_now() - ts;
    ts = wall_now();
    if (c.sections & BENCH_SURFACE) {
        bench_progress("surface: one analytic ball against grid size");
        /* The quick run leaves out the finest cell, most of this section's time. */
        balls = bench_ball_errors(ball, c.quick ? 4 : 8);
    }
    walls[3] = wall_now() - ts;
    ts = wall_now();
    if ((c.sections & BENCH_SCALING) && any_particles)
        particles_scaling(&c);
    walls[4] = wall_now() - ts;
    ts = wall_now();
    if ((c.sections & BENCH_MESH) && any_mesh)
        mesh_blobs(&c);
    walls[5] = wall_now() - ts;
    ts = wall_now();
    if (c.sections & BENCH_DEMAND)
        bench_demand(&c);
    walls[6] = wall_now() - ts;
    static bench_level_timing timing[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    if (pool) {
        bench_progress("accuracy: this process's own measurements are done; waiting for the "
                       "accuracy runs, %d at a time", c.jobs);
        pool_limit = c.jobs;
        bench_accuracy_finish(pool, acc, noise, conv, timing);
        pool = NULL;
    }
    /* The costs whose long runs timed them (none, if the runs could not start). */
    for (int b = 0; b < n && (c.sections & BENCH_COSTS) && (c.sections & BENCH_LONG); b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT && selected[b]; q++) {
            if (!cost[b][q].done)
                continue;
            if (timing[b][q].done) {
                apply_timing(&cost[b][q], &timing[b][q]);
            } else {
                cost[b][q].done = 0;
                bench_progress("%s %s: no cost: its long run did not finish", names[b],
                               lava_cli_quality_name((lava_quality)q));
            }
        }
    walls[1] = walls[2] = wall_now() - t0;   /* the accuracy runs went on from the start */

    if (c.sections & BENCH_COSTS)
        print_costs(&c, names, n, cost);
    if (c.sections & (BENCH_COSTS | BENCH_LONG))
        print_quality(&c, names, n, cost, acc, noise);
    if (c.sections & BENCH_CONV)
        print_convergence(&c, names, n, conv);
    if (c.sections & BENCH_SURFACE)
        print_balls(&c, ball, balls);

    time_t now = time(NULL);
    char today[16];
    strftime(today, sizeof today, "%Y-%m-%d", gmtime(&now));
    for (int i = 0; i < SECTION_COUNT; i++) {
        if (!(c.sections & (1u << i)) || (i == 4 && !any_particles) || (i == 5 && !any_mesh))
            continue;
        section_run *r = &runs[i];
        snprintf(r->run, sizeof r->run, "%s", c.quick ? "quick" : "full");
        snprintf(r->date, sizeof r->date, "%s", today);
        snprintf(r->backends, sizeof r->backends, "%s",
                 only_backends && i != 7 && i != 6 && i != 3 ? only_backends : "all");
        for (char *s = strchr(r->backends, ','); s; s = strchr(s, ','))
            *s = ' ';   /* one CSV field */
        r->wall_s = walls[i];
        r->long_run_s = c.long_run;
    }
    if (c.sections & BENCH_PLOT) {
        ts = wall_now();
        static bench_plot_point pts[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
        for (int b = 0; b < n; b++)
            for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
                pts[b][q] = (bench_plot_point){level_cost_ms(&cost[b][q]), acc[b][q].err_longrun};
        char path[4096], err[8192];
        snprintf(path, sizeof path, "%s/pareto.png", c.out_dir);
        if (bench_plot_write(path, names, n, pts, err, sizeof err) != 0)
            bench_progress("%s", err);
        char *md = NULL;
        size_t md_len = 0;
        FILE *mf = open_memstream(&md, &md_len);
        if (mf) {
            write_markdown(mf, names, n, cost, acc, noise, conv, ball, balls, runs);
            fclose(mf);
            snprintf(path, sizeof path, "%s/summary.md", c.out_dir);
            FILE *sf = fopen(path, "w");
            if (sf) {
                fputs(md, sf);
                fclose(sf);
            }
            if (c.doc && update_doc(c.doc, md) != 0)
                bench_progress("%s: not updated", c.doc);
            free(md);
        }
        runs[7].wall_s = wall_now() - ts;
    }
    save_runs(&c, runs);
    double took = wall_now() - t0;
    printf("\nCSV, plot and summary.md in %s/\n", c.out_dir);
    bench_progress("took %.1f min wall (planned %.1f), %.0f s CPU in this process and its "
                   "children (%.2f cores busy on average)", took / 60.0, p.total_s / 60.0,
                   cpu_all() - cpu0, took > 0 ? (cpu_all() - cpu0) / took : 0.0);
    return 0;
}
