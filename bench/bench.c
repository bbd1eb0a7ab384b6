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

#define SURFACE_PIXELS_PER_CELL 5.0   /* as the program sizes its grid */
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
    double peak_rss_mb;
} level_cost;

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

int bench_scene_open(bench_scene *s, const char *backend, lava_quality quality,
                     const bench_set *sets, int set_count, uint64_t seed, char *err, size_t n)
{
    memset(s, 0, sizeof *s);
    char path[4096];
    lava_setting settings[LAVA_CLI_MAX_SETS];
    for (int i = 0; i < set_count && i < LAVA_CLI_MAX_SETS; i++) {
        memset(&settings[i], 0, sizeof settings[i]);
        snprintf(settings[i].key, sizeof settings[i].key, "%s", sets[i].key);
        snprintf(settings[i].value, sizeof settings[i].value, "%.17g", sets[i].value);
        snprintf(settings[i].origin, sizeof settings[i].origin, "bench %s=%g", sets[i].key,
                 sets[i].value);
    }
    if (lava_theme_find(LAVA_DEFAULT_THEME, path, sizeof path, err, n) != 0 ||
        lava_theme_load(path, &s->theme, err, n, NULL, NULL) != 0 ||
        lava_plugin_find(backend, NULL, &s->plugin, err, n) != 0)
        return -1;
    if (lava_params_resolve_quality(&s->plugin.backend, quality, &s->theme, settings,
                                    set_count < LAVA_CLI_MAX_SETS ? set_count
                                                                  : LAVA_CLI_MAX_SETS,
                                    &s->values, err, n, NULL, NULL) != 0) {
        lava_plugin_close(&s->plugin);
        return -1;
    }
    lava_theme_lamp(&s->theme, &s->lamp);
    lava_create_info info = {sizeof info, &s->lamp, s->values.backend, seed};
    s->sim = s->plugin.backend.create(&info, err, n);
    if (!s->sim) {
        lava_plugin_close(&s->plugin);
        return -1;
    }
    return 0;
}

void bench_scene_close(bench_scene *s)
{
    if (s->sim)
        s->plugin.backend.destroy(s->sim);
    s->sim = NULL;
    lava_plugin_close(&s->plugin);
}

void bench_scene_run(bench_scene *s, double seconds)
{
    long steps = lround(seconds / LAVA_PHYSICS_STEP);
    for (long i = 0; i < steps; i++)
        s->plugin.backend.step(s->sim, LAVA_PHYSICS_STEP);
}

int bench_scene_set(bench_scene *s, const char *key, double value)
{
    const lava_backend *b = &s->plugin.backend;
    int i = lava_params_index(b->params, b->param_count, key);
    char err[512];
    if (i < 0 || !b->set_param || lava_params_check(&b->params[i], value, err, sizeof err) != 0)
        return -1;
    return b->set_param(s->sim, (uint32_t)i, value, err, sizeof err);
}

/* CPU seconds per simulated second of physics alone. */
static double time_physics(bench_scene *s, double seconds)
{
    double t0 = bench_cpu_now();
    bench_scene_run(s, seconds);
    return (bench_cpu_now() - t0) / seconds;
}

void bench_view_demand(const bench_scene *s, uint32_t wants, lava_demand *demand)
{
    lava_camera cam;
    double bottom, top, radius;
    lava_lathe_bounds(&s->theme, &bottom, &top, &radius);
    lava_camera_init(&cam, (float)bottom, (float)top, (float)radius, BENCH_FRAME_WIDTH,
                     BENCH_FRAME_HEIGHT);
    float p0[3] = {0, 0, 0}, p1[3] = {0, (float)s->theme.bottle.height, 0}, x, y0, y1;
    lava_camera_project(&cam, p0, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, &x, &y0);
    lava_camera_project(&cam, p1, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, &x, &y1);
    *demand = (lava_demand){
        .struct_size = sizeof *demand, .wants = wants,
        .viewport_width = BENCH_FRAME_WIDTH, .viewport_height = BENCH_FRAME_HEIGHT,
        .bottle_pixels = fabs((double)y0 - y1), .visible_y0 = 0,
        .visible_y1 = s->theme.bottle.height, .frame_budget = 1.0 / BENCH_FRAME_RATE,
    };
}

lava_surface_options bench_surface_options(const bench_scene *s, const lava_demand *demand)
{
    lava_surface_options so = lava_surface_options_default();
    so.cell_size = s->values.host[LAVA_HOST_GRID_CELL] > 0
                       ? s->values.host[LAVA_HOST_GRID_CELL]
                       : lava_surface_cell_for_view(s->theme.bottle.height, demand->bottle_pixels,
                                                    SURFACE_PIXELS_PER_CELL);
    so.threshold = s->values.host[LAVA_HOST_ISO_THRESHOLD];
    return so;
}

/* Fill and surface as the program does it at 600x900: ms per frame and triangles. */
static void time_surface(bench_scene *s, int frames, double *ms_per_frame, double *triangles)
{
    lava_demand demand;
    bench_view_demand(s, LAVA_WANT_SURFACE, &demand);
    lava_surface *surface = lava_surface_create();
    lava_geometry wax = {0};
    lava_surface_options so = bench_surface_options(s, &demand);
    double spent = 0, tris = 0;
    for (int f = 0; f < frames; f++) {
        bench_scene_run(s, 1.0 / BENCH_FRAME_RATE);
        lava_frame frame;
        memset(&frame, 0, sizeof frame);
        frame.struct_size = sizeof frame;
        double t0 = bench_cpu_now();
        s->plugin.backend.fill_frame(s->sim, &demand, &frame);
        lava_geometry_clear(&wax);
        if (frame.group_count)
            lava_surface_build(surface, frame.groups, frame.group_count, &so, &wax, NULL);
        spent += bench_cpu_now() - t0;
        tris += wax.index_count / 3.0;
        for (uint32_t m = 0; m < frame.mesh_count; m++)
            tris += frame.meshes[m].index_count / 3.0;
    }
    lava_geometry_free(&wax);
    lava_surface_destroy(surface);
    *ms_per_frame = frames ? spent * 1000.0 / frames : 0;
    *triangles = frames ? tris / frames : 0;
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

/* The program headless at 600x900 for `frames` frames of one backend and level. */
static int run_program(const char *backend, lava_quality q, long frames, double *cpu_s,
                       double *rss_mb)
{
    char frames_arg[32], out[] = "/tmp/lavabench-XXXXXX.png";
    int fd = mkstemps(out, 4);
    if (fd < 0)
        return -1;
    close(fd);
    snprintf(frames_arg, sizeof frames_arg, "%ld", frames);
    /* Frames from a cold start at 30 per simulated second: each one's cost is its 1/30 s of
       physics, the surface and the rendering, as in a window. */
    char *argv[] = {"lavalamp", "--headless", "--backend", (char *)backend, "--quality",
                    (char *)lava_cli_quality_name(q), "--size", "600x900", "--frames",
                    frames_arg, "--rate", "30", "--output", out, NULL};
    int rc = bench_run_program(argv, 14, cpu_s, rss_mb);
    unlink(out);
    return rc;
}

static int measure_level(const char *name, lava_quality q, const bench_config *c,
                         level_cost *r)
{
    memset(r, 0, sizeof *r);
    bench_scene s;
    char err[8192];
    const char *level = lava_cli_quality_name(q);
    if (bench_scene_open(&s, name, q, NULL, 0, BENCH_SEED, err, sizeof err) != 0) {
        bench_progress("%s %s: skipped: %s", name, level, err);
        return -1;
    }
    bench_progress("%s %s: warming up %.0f simulated s, physics for %.0f, surface %d frames",
                   name, level, c->warmup, c->physics_time, c->surface_frames);
    bench_scene_run(&s, c->warmup);
    r->physics_ms_per_sim_s = time_physics(&s, c->physics_time) * 1000.0;
    time_surface(&s, c->surface_frames, &r->surface_ms_per_frame, &r->triangles_per_frame);
    bench_scene_close(&s);

    /* Whole frames: the difference of a long and a one-frame run removes start-up cost. */
    bench_progress("%s %s: %d whole headless frames at 600x900", name, level, c->whole_frames);
    double cpu_one, cpu_many, rss_one, rss_many;
    if (run_program(name, q, 1, &cpu_one, &rss_one) != 0 ||
        run_program(name, q, 1 + c->whole_frames, &cpu_many, &rss_many) != 0) {
        bench_progress("%s %s: the program failed", name, level);
        return -1;
    }
    r->frame_cpu_ms = (cpu_many - cpu_one) * 1000.0 / c->whole_frames;
    r->peak_rss_mb = rss_many;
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

static uint64_t scene_substeps(bench_scene *s)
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
        bench_scene s;
        char err[8192];
        if (bench_scene_open(&s, "particles", LAVA_QUALITY_DEFAULT, &set, 1, BENCH_SEED, err,
                             sizeof err) != 0) {
            bench_progress("particles scaling: %s", err);
            break;
        }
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
    bench_scene probe;
    char err[8192];
    if (bench_scene_open(&probe, "mesh", LAVA_QUALITY_DEFAULT, NULL, 0, BENCH_SEED, err,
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
            bench_scene s;
            if (bench_scene_open(&s, "mesh", LAVA_QUALITY_DEFAULT, sets, 3, BENCH_SEED, err,
                                 sizeof err) != 0) {
                bench_progress("mesh blobs: %s", err);
                continue;
            }
            bench_progress("mesh: %d blobs at level %d", blobs[i], levels[l]);
            bench_scene_run(&s, c->quick ? 2.0 : 10.0);
            double ms = time_physics(&s, seconds) * 1000.0 * LAVA_PHYSICS_STEP;
            printf("  %6d %6d %12.3f\n", blobs[i], levels[l], ms);
            fprintf(csv, "%d,%d,%.4f\n", blobs[i], levels[l], ms);
            bench_scene_close(&s);
        }
    fclose(csv);
}

static void collect(void *user, const lava_plugin *p)
{
    char (*names)[64] = user;
    for (int i = 0; i < BENCH_MAX_BACKENDS; i++)
        if (!names[i][0]) {
            snprintf(names[i], 64, "%s", p->backend.name);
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

/* The generated markdown: the quality table, the pick, convergence and surface error. */
static void write_markdown(FILE *md, const bench_config *c, char names[][64], int n,
                           level_cost cost[][LAVA_QUALITY_COUNT],
                           bench_accuracy acc[][LAVA_QUALITY_COUNT], const bench_accuracy *noise,
                           const bench_convergence *conv, const bench_ball_error *ball,
                           int balls)
{
    time_t now = time(NULL);
    char when[64];
    strftime(when, sizeof when, "%Y-%m-%d", gmtime(&now));
    fprintf(md, "Figures from a %s run (`%s`%s) on %s, seed %d, default theme; long runs of "
                "%.0f simulated s, the first %.0f not counted. Timings are CPU time: compare "
                "ratios within one run.\n\n",
            c->quick ? "quick" : "full", c->quick ? "make bench BENCH=quick" : "make bench",
            c->long_run != (c->quick ? 30.0 : 600.0) ? ", long runs set by --long" : "", when,
            BENCH_SEED, c->long_run, c->long_skip);
    fprintf(md, "| backend | level | physics ms/sim s | surface ms/frame | cost ms/sim s | "
                "x ultra | frame CPU ms | peak MB | height W1 | blobs | rise W1 | fall W1 | "
                "long-run error | wax volume | outside, non-finite |\n");
    fprintf(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            const level_cost *r = &cost[b][q];
            const bench_accuracy *a = &acc[b][q];
            double ratio = level_cost_ms(&cost[b][LAVA_QUALITY_ULTRA]) / level_cost_ms(r);
            char volume[32] = "n/a (2D)";
            if (isfinite(a->volume_ratio))
                snprintf(volume, sizeof volume, "%.3f", a->volume_ratio);
            fprintf(md, "| %s | %s%s | %.1f | %.2f | %.1f | 1/%.1f | %.1f | %.0f | %.1f%% | "
                        "%.1f (%.1f%%) | %.1f%% | %.1f%% | **%.1f%%** | %s | %llu, %llu |\n",
                    names[b], lava_cli_quality_name((lava_quality)q),
                    q == LAVA_QUALITY_DEFAULT ? " (default)" : "", r->physics_ms_per_sim_s,
                    r->surface_ms_per_frame, level_cost_ms(r), ratio, r->frame_cpu_ms,
                    r->peak_rss_mb, 100 * a->err_height, a->mean_blobs, 100 * a->err_blobs,
                    100 * a->err_rise, 100 * a->err_fall, 100 * a->err_longrun, volume,
                    (unsigned long long)a->outside_glass, (unsigned long long)a->non_finite);
        }
    fprintf(md, "\nNoise floor (the default level against itself with seed %d, same "
                "measures):", BENCH_SEED + 1);
    for (int b = 0; b < n; b++)
        fprintf(md, " %s %.1f%%%s", names[b], 100 * noise[b].err_longrun, b + 1 < n ? ";" : ".");
    fprintf(md, "\n\nBest trade (the cheapest level within %.0f%% of ultra's long-run "
                "statistics):", 100 * LONGRUN_GOAL);
    for (int b = 0; b < n; b++) {
        int best = best_level(cost[b], acc[b]);
        fprintf(md, " %s **%s**%s", names[b],
                best >= 0 ? lava_cli_quality_name((lava_quality)best) : "none",
                b + 1 < n ? ";" : ".");
    }
    fprintf(md, " The default is **%s**.\n\n", lava_cli_quality_name(LAVA_QUALITY_DEFAULT));
    fprintf(md, "![error against cost](../bench/results/pareto.png)\n\n");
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

int main(int argc, char **argv)
{
    bench_config c = {0, 2, 30.0, 20.0, 60, 60, 600.0, 90.0, 0.25, 5, "bench/results", NULL};
    double long_run = 0;   /* --long: another length of the long runs, simulated s */
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            c.quick = 1;
        else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc)
            c.out_dir = argv[++i];
        else if (strcmp(argv[i], "--doc") == 0 && i + 1 < argc)
            c.doc = argv[++i];
        else if (strcmp(argv[i], "--jobs") == 0 && i + 1 < argc && atoi(argv[i + 1]) > 0)
            c.jobs = atoi(argv[++i]);
        else if (strcmp(argv[i], "--long") == 0 && i + 1 < argc && atof(argv[i + 1]) >= 10)
            long_run = atof(argv[++i]);
        else {
            fprintf(stderr, "usage: %s [--quick] [--out DIR] [--doc FILE.md] [--jobs N] "
                            "[--long SECONDS]\n", argv[0]);
            return 2;
        }
    }
    if (c.quick) {
        c.warmup = 5.0;
        c.physics_time = 2.0;
        c.surface_frames = 10;
        c.whole_frames = 10;
        c.long_run = 30.0;
        c.long_skip = 10.0;
        c.halvings = 3;
    }
    if (long_run > 0) {
        c.long_run = long_run;
        c.long_skip = 0.15 * long_run;   /* as 90 s of the full 600 */
    }
    mkdir(c.out_dir, 0755);

    char names[BENCH_MAX_BACKENDS][64];
    memset(names, 0, sizeof names);
    lava_plugin_list(NULL, collect, NULL, names);
    int n = 0;
    while (n < BENCH_MAX_BACKENDS && names[n][0])
        n++;

    /* Costs first, one at a time so nothing else runs beside them; then the accuracy runs in
       parallel, the dearest (by the measured cost) first. */
    static level_cost cost[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    static double physics_ms[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            measure_level(names[b], (lava_quality)q, &c, &cost[b][q]);
            physics_ms[b][q] = cost[b][q].physics_ms_per_sim_s;
        }
    static bench_accuracy acc[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    static bench_accuracy noise[BENCH_MAX_BACKENDS];
    static bench_convergence conv[BENCH_MAX_BACKENDS];
    if (n)
        bench_accuracy_run(&c, names, n, physics_ms, acc, noise, conv);

    bench_progress("surface: one analytic ball against grid size");
    bench_ball_error ball[8];
    int balls = bench_ball_errors(ball, 8);

    /* The table every earlier run printed: each backend at the default level. */
    FILE *csv = open_csv(&c, "backends.csv");
    if (!csv)
        return 1;
    fprintf(csv, "backend,physics_ms_per_sim_s,surface_ms_per_frame,triangles_per_frame,"
                 "frame_cpu_ms,peak_rss_mb\n");
    printf("\nbackends at the default level (%s), seed %d, after %.0f simulated s (%s run)\n",
           lava_cli_quality_name(LAVA_QUALITY_DEFAULT), BENCH_SEED, c.warmup,
           c.quick ? "quick" : "full");
    printf("  %-10s %16s %14s %12s %16s %10s\n", "backend", "physics ms/sim s",
           "surface ms/fr", "triangles", "frame CPU ms", "peak MB");
    int particles = -1;
    for (int b = 0; b < n; b++) {
        const level_cost *r = &cost[b][LAVA_QUALITY_DEFAULT];
        if (strcmp(names[b], "particles") == 0)
            particles = b;
        printf("  %-10s %16.1f %14.2f %12.0f %16.2f %10.1f\n", names[b],
               r->physics_ms_per_sim_s, r->surface_ms_per_frame, r->triangles_per_frame,
               r->frame_cpu_ms, r->peak_rss_mb);
        fprintf(csv, "%s,%.3f,%.4f,%.0f,%.4f,%.2f\n", names[b], r->physics_ms_per_sim_s,
                r->surface_ms_per_frame, r->triangles_per_frame, r->frame_cpu_ms,
                r->peak_rss_mb);
    }
    fclose(csv);
    const level_cost *pc = particles >= 0 ? &cost[particles][LAVA_QUALITY_DEFAULT] : NULL;
    for (int b = 0; pc && pc->done && b < n; b++)
        if (b != particles)
            printf("  %s / particles: physics %.3f, whole frame %.3f\n", names[b],
                   cost[b][LAVA_QUALITY_DEFAULT].physics_ms_per_sim_s / pc->physics_ms_per_sim_s,
                   cost[b][LAVA_QUALITY_DEFAULT].frame_cpu_ms / pc->frame_cpu_ms);
    bench_demand(&c);

    /* Every level: cost and error against ultra. */
    FILE *q_csv = open_csv(&c, "quality.csv");
    if (!q_csv)
        return 1;
    fprintf(q_csv, "backend,level,physics_ms_per_sim_s,surface_ms_per_frame,cost_ms_per_sim_s,"
                   "frame_cpu_ms,peak_rss_mb,mean_height_cm,w1_height_cm,err_height,mean_blobs,"
                   "err_blobs,mean_rise_cm_s,w1_rise_cm_s,err_rise,mean_fall_cm_s,"
                   "w1_fall_cm_s,err_fall,err_longrun,volume_ratio,outside_glass,non_finite\n");
    printf("\nquality levels: cost, and long-run statistics against ultra over %.0f simulated "
           "s\n  %-10s %-7s %12s %10s %9s %8s %8s %8s %8s %9s %8s %s\n", c.long_run, "backend",
           "level", "cost ms/s", "x ultra", "frame ms", "height", "blobs", "rise", "fall",
           "long-run", "volume", "invariants");
    static bench_plot_point pts[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    int worst_invariants = 0;
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            const level_cost *r = &cost[b][q];
            const bench_accuracy *a = &acc[b][q];
            double ratio = level_cost_ms(&cost[b][LAVA_QUALITY_ULTRA]) / level_cost_ms(r);
            pts[b][q] = (bench_plot_point){level_cost_ms(r), a->err_longrun};
            if (a->outside_glass || a->non_finite)
                worst_invariants = 1;
            printf("  %-10s %-7s %12.1f %10.1f %9.1f %7.1f%% %7.1f%% %7.1f%% %7.1f%% %8.1f%% "
                   "%8.3f %llu,%llu\n", names[b], lava_cli_quality_name((lava_quality)q),
                   level_cost_ms(r), ratio, r->frame_cpu_ms, 100 * a->err_height,
                   100 * a->err_blobs, 100 * a->err_rise, 100 * a->err_fall,
                   100 * a->err_longrun, a->volume_ratio, (unsigned long long)a->outside_glass,
                   (unsigned long long)a->non_finite);
            fprintf(q_csv, "%s,%s,%.3f,%.4f,%.3f,%.3f,%.2f,%.4f,%.4f,%.5f,%.3f,%.5f,%.4f,%.4f,"
                           "%.5f,%.4f,%.4f,%.5f,%.5f,%.4f,%llu,%llu\n",
                    names[b], lava_cli_quality_name((lava_quality)q), r->physics_ms_per_sim_s,
                    r->surface_ms_per_frame, level_cost_ms(r), r->frame_cpu_ms, r->peak_rss_mb,
                    a->mean_height, a->w1_height, a->err_height, a->mean_blobs, a->err_blobs,
                    a->mean_rise, a->w1_rise, a->err_rise, a->mean_fall, a->w1_fall,
                    a->err_fall, a->err_longrun, a->volume_ratio,
                    (unsigned long long)a->outside_glass, (unsigned long long)a->non_finite);
        }
    for (int b = 0; b < n; b++)
        fprintf(q_csv, "%s,%s-seed%d,,,,,,%.4f,%.4f,%.5f,%.3f,%.5f,%.4f,%.4f,%.5f,%.4f,%.4f,"
                       "%.5f,%.5f,%.4f,%llu,%llu\n",
                names[b], lava_cli_quality_name(LAVA_QUALITY_DEFAULT), BENCH_SEED + 1,
                noise[b].mean_height, noise[b].w1_height, noise[b].err_height,
                noise[b].mean_blobs, noise[b].err_blobs, noise[b].mean_rise, noise[b].w1_rise,
                noise[b].err_rise, noise[b].mean_fall, noise[b].w1_fall, noise[b].err_fall,
                noise[b].err_longrun, noise[b].volume_ratio,
                (unsigned long long)noise[b].outside_glass,
                (unsigned long long)noise[b].non_finite);
    fclose(q_csv);
    printf("  (height, rise, fall: Wasserstein-1 over ultra's mean; blobs: relative error of "
           "the mean count;\n   long-run: the largest of the four; volume: enclosed surface "
           "/ wax volume; invariants: outside glass, non-finite)\n");
    for (int b = 0; b < n; b++) {
        int best = best_level(cost[b], acc[b]);
        const level_cost *d = &cost[b][LAVA_QUALITY_DEFAULT];
        double ratio = level_cost_ms(&cost[b][LAVA_QUALITY_ULTRA]) / level_cost_ms(d);
        printf("  %s: best trade %s; default %s is %.1f%% from ultra at 1/%.1f of its cost "
               "(goal: %.0f%%, 1/%.0f; noise floor %.1f%%)%s\n", names[b],
               best >= 0 ? lava_cli_quality_name((lava_quality)best) : "none",
               lava_cli_quality_name(LAVA_QUALITY_DEFAULT),
               100 * acc[b][LAVA_QUALITY_DEFAULT].err_longrun, ratio, 100 * LONGRUN_GOAL,
               COST_GOAL, 100 * noise[b].err_longrun,
               best >= 0 && best != LAVA_QUALITY_DEFAULT ? "  <- differs from the default"
                                                         : "");
    }
    if (worst_invariants)
        printf("  INVARIANTS VIOLATED: see the invariants column\n");

    FILE *cv_csv = open_csv(&c, "convergence.csv");
    if (cv_csv) {
        fprintf(cv_csv, "backend,knob,step_s,rms_cm,order,reference_step_s\n");
        printf("\ntrajectory error after %.0f s from one state against a 4x finer step\n",
               1.0);
        for (int b = 0; b < n; b++)
            for (int k = 0; k < conv[b].count; k++) {
                printf("  %-10s %-10s step %-10.3g RMS %-12.4g order %.2f\n", names[b],
                       conv[b].knob, conv[b].step[k], conv[b].rms[k], conv[b].order[k]);
                fprintf(cv_csv, "%s,%s,%.6g,%.6g,%.4f,%.6g\n", names[b], conv[b].knob,
                        conv[b].step[k], conv[b].rms[k], conv[b].order[k], conv[b].finest);
            }
        fclose(cv_csv);
    }
    FILE *ball_csv = open_csv(&c, "surface_ball.csv");
    if (ball_csv) {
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

    char path[4096], err[8192];
    snprintf(path, sizeof path, "%s/pareto.png", c.out_dir);
    if (bench_plot_write(path, names, n, pts, err, sizeof err) != 0)
        bench_progress("%s", err);

    if (particles >= 0)
        particles_scaling(&c);
    for (int b = 0; b < n; b++)
        if (strcmp(names[b], "mesh") == 0)
            mesh_blobs(&c);

    char *md = NULL;
    size_t md_len = 0;
    FILE *mf = open_memstream(&md, &md_len);
    if (mf) {
        write_markdown(mf, &c, names, n, cost, acc, noise, conv, ball, balls);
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
    printf("\nCSV, plot and summary.md in %s/\n", c.out_dir);
    return 0;
}
