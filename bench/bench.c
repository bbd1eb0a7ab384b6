/* lavabench: what each backend costs on the same seeded scene of the default theme, measured
   in one run so the ratios compare like with like. Prints a table, writes bench/results/. */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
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
#include "params.h"
#include "plugin.h"
#include "stepper.h"
#include "surface.h"
#include "theme.h"

#define FRAME_WIDTH 600
#define FRAME_HEIGHT 900
#define FRAME_RATE 30.0            /* frames per simulated second, as --rate's default */
#define SURFACE_PIXELS_PER_CELL 5.0   /* as the program sizes its grid */
#define MAX_BACKENDS 16

typedef struct bench_config {
    int quick;
    double warmup;         /* simulated seconds before anything is timed */
    double physics_time;   /* simulated seconds timed */
    int surface_frames;
    int whole_frames;
    const char *out_dir;
} bench_config;

typedef struct backend_result {
    char name[64];
    double physics_ms_per_sim_s;
    double surface_ms_per_frame;
    double triangles_per_frame;
    double frame_cpu_ms;          /* whole headless frame at 600x900, all threads */
    double peak_rss_mb;
} backend_result;

static double cpu_now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

static void progress(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("bench: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
}

static lava_setting setting(const char *key, double value)
{
    lava_setting s;
    memset(&s, 0, sizeof s);
    snprintf(s.key, sizeof s.key, "%s", key);
    snprintf(s.value, sizeof s.value, "%.17g", value);
    snprintf(s.origin, sizeof s.origin, "bench %s=%g", key, value);
    return s;
}

/* A running simulation of the default theme, created as the program would create it. */
typedef struct scene {
    lava_theme theme;
    lava_lamp lamp;
    lava_plugin plugin;
    lava_param_values values;
    lava_sim *sim;
} scene;

static int scene_open(scene *s, const char *backend, const lava_setting *sets, int n_sets,
                      char *err, size_t n)
{
    memset(s, 0, sizeof *s);
    char path[4096];
    if (lava_theme_find(LAVA_DEFAULT_THEME, path, sizeof path, err, n) != 0 ||
        lava_theme_load(path, &s->theme, err, n, NULL, NULL) != 0 ||
        lava_plugin_find(backend, NULL, &s->plugin, err, n) != 0)
        return -1;
    if (lava_params_resolve(&s->plugin.backend, &s->theme, sets, n_sets, &s->values, err, n,
                            NULL, NULL) != 0) {
        lava_plugin_close(&s->plugin);
        return -1;
    }
    lava_theme_lamp(&s->theme, &s->lamp);
    lava_create_info info = {sizeof info, &s->lamp, s->values.backend, 1};
    s->sim = s->plugin.backend.create(&info, err, n);
    if (!s->sim) {
        lava_plugin_close(&s->plugin);
        return -1;
    }
    return 0;
}

static void scene_close(scene *s)
{
    if (s->sim)
        s->plugin.backend.destroy(s->sim);
    lava_plugin_close(&s->plugin);
}

static void scene_run(scene *s, double seconds)
{
    long steps = lround(seconds / LAVA_PHYSICS_STEP);
    for (long i = 0; i < steps; i++)
        s->plugin.backend.step(s->sim, LAVA_PHYSICS_STEP);
}

/* CPU seconds per simulated second of physics alone. */
static double time_physics(scene *s, double seconds)
{
    double t0 = cpu_now();
    scene_run(s, seconds);
    return (cpu_now() - t0) / seconds;
}

/* The frame's demand and surfacing exactly as the program does it at 600x900. */
static void time_surface(scene *s, int frames, double *ms_per_frame, double *triangles)
{
    lava_camera cam;
    double bottom, top, radius;
    lava_lathe_bounds(&s->theme, &bottom, &top, &radius);
    lava_camera_init(&cam, (float)bottom, (float)top, (float)radius, FRAME_WIDTH, FRAME_HEIGHT);
    float p0[3] = {0, 0, 0}, p1[3] = {0, (float)s->theme.bottle.height, 0}, x, y0, y1;
    lava_camera_project(&cam, p0, FRAME_WIDTH, FRAME_HEIGHT, &x, &y0);
    lava_camera_project(&cam, p1, FRAME_WIDTH, FRAME_HEIGHT, &x, &y1);
    lava_demand demand = {
        .struct_size = sizeof demand, .wants = LAVA_WANT_SURFACE,
        .viewport_width = FRAME_WIDTH, .viewport_height = FRAME_HEIGHT,
        .bottle_pixels = fabs((double)y0 - y1), .visible_y0 = 0,
        .visible_y1 = s->theme.bottle.height, .frame_budget = 1.0 / FRAME_RATE,
    };
    lava_surface *surface = lava_surface_create();
    lava_geometry wax = {0};
    lava_surface_options so = lava_surface_options_default();
    so.cell_size = s->values.host[LAVA_HOST_GRID_CELL] > 0
                       ? s->values.host[LAVA_HOST_GRID_CELL]
                       : lava_surface_cell_for_view(s->theme.bottle.height, demand.bottle_pixels,
                                                    SURFACE_PIXELS_PER_CELL);
    so.threshold = s->values.host[LAVA_HOST_ISO_THRESHOLD];
    double spent = 0, tris = 0;
    for (int f = 0; f < frames; f++) {
        scene_run(s, 1.0 / FRAME_RATE);
        lava_frame frame;
        memset(&frame, 0, sizeof frame);
        frame.struct_size = sizeof frame;
        double t0 = cpu_now();
        s->plugin.backend.fill_frame(s->sim, &demand, &frame);
        lava_geometry_clear(&wax);
        if (frame.group_count)
            lava_surface_build(surface, frame.groups, frame.group_count, &so, &wax, NULL);
        spent += cpu_now() - t0;
        tris += wax.index_count / 3.0;
        for (uint32_t m = 0; m < frame.mesh_count; m++)
            tris += frame.meshes[m].index_count / 3.0;
    }
    lava_geometry_free(&wax);
    lava_surface_destroy(surface);
    *ms_per_frame = frames ? spent * 1000.0 / frames : 0;
    *triangles = frames ? tris / frames : 0;
}

/* Runs the program headless in a child: CPU time (all threads) and peak resident memory. */
static int run_program(const char *backend, long frames, double *cpu_s, double *rss_mb)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0)
        return -1;
    if (pid == 0) {
        if (!freopen("/dev/null", "w", stdout))
            _exit(1);
        char frames_arg[32], out[] = "/tmp/lavabench-XXXXXX.png";
        int fd = mkstemps(out, 4);
        if (fd < 0)
            _exit(1);
        close(fd);
        snprintf(frames_arg, sizeof frames_arg, "%ld", frames);
        /* Frames from a cold start at 30 per simulated second: each one's cost is its
           1/30 s of physics, the surface and the rendering, as in a window. */
        char *argv[] = {"lavalamp", "--headless", "--backend", (char *)backend, "--size",
                        "600x900", "--frames", frames_arg, "--rate", "30", "--output", out,
                        NULL};
        int status = lava_app_main(12, argv);
        unlink(out);
        _exit(status);
    }
    int status;
    struct rusage ru;
    if (wait4(pid, &status, 0, &ru) != pid || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
        return -1;
    *cpu_s = (double)ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 +
             (double)ru.ru_stime.tv_sec + ru.ru_stime.tv_usec * 1e-6;
    *rss_mb = ru.ru_maxrss / 1024.0;
    return 0;
}

static int measure_backend(const char *name, const bench_config *c, backend_result *r)
{
    memset(r, 0, sizeof *r);
    snprintf(r->name, sizeof r->name, "%.63s", name);
    scene s;
    char err[8192];
    if (scene_open(&s, name, NULL, 0, err, sizeof err) != 0) {
        progress("%s: skipped: %s", name, err);
        return -1;
    }
    progress("%s: warming up %.0f simulated s", name, c->warmup);
    scene_run(&s, c->warmup);
    progress("%s: physics for %.0f simulated s", name, c->physics_time);
    r->physics_ms_per_sim_s = time_physics(&s, c->physics_time) * 1000.0;
    progress("%s: surface, %d frames", name, c->surface_frames);
    time_surface(&s, c->surface_frames, &r->surface_ms_per_frame, &r->triangles_per_frame);
    scene_close(&s);

    /* Whole frames: the difference of a long and a one-frame run removes start-up cost. */
    progress("%s: %d whole headless frames at 600x900", name, c->whole_frames);
    double cpu_one, cpu_many, rss_one, rss_many;
    if (run_program(name, 1, &cpu_one, &rss_one) != 0 ||
        run_program(name, 1 + c->whole_frames, &cpu_many, &rss_many) != 0) {
        progress("%s: the program failed", name);
        return -1;
    }
    r->frame_cpu_ms = (cpu_many - cpu_one) * 1000.0 / c->whole_frames;
    r->peak_rss_mb = rss_many;
    return 0;
}

/* The particles backend's cost per particle as N grows (the cell list should keep it flat). */
static void particles_scaling(const bench_config *c, FILE *csv)
{
    const int counts[] = {250, 1000, 4000, 16000};
    printf("\nparticles: physics cost against particle count (%.1f simulated s each)\n",
           c->quick ? 0.5 : 2.0);
    printf("  %8s %14s %18s %16s\n", "N", "ms/sim s", "us/particle/step", "particle-steps/s");
    fprintf(csv, "particles,ms_per_sim_s,us_per_particle_step,particle_steps_per_s\n");
    for (size_t i = 0; i < sizeof counts / sizeof counts[0]; i++) {
        lava_setting set = setting("particles", counts[i]);
        scene s;
        char err[8192];
        if (scene_open(&s, "particles", &set, 1, err, sizeof err) != 0) {
            progress("particles scaling: %s", err);
            return;
        }
        progress("particles: N = %d", counts[i]);
        scene_run(&s, c->quick ? 1.0 : 5.0);
        double seconds = c->quick ? 0.5 : 2.0;
        double per_sim_s = time_physics(&s, seconds);
        double steps_per_sim_s = 1.0 / LAVA_PHYSICS_STEP;
        double us = per_sim_s / steps_per_sim_s / counts[i] * 1e6;
        printf("  %8d %14.1f %18.3f %16.3g\n", counts[i], per_sim_s * 1000, us, 1e6 / us);
        fprintf(csv, "%d,%.3f,%.5f,%.0f\n", counts[i], per_sim_s * 1000, us, 1e6 / us);
        scene_close(&s);
    }
}

static void collect(void *user, const lava_plugin *p)
{
    char (*names)[64] = user;
    for (int i = 0; i < MAX_BACKENDS; i++)
        if (!names[i][0]) {
            snprintf(names[i], 64, "%s", p->backend.name);
            return;
        }
}

int main(int argc, char **argv)
{
    bench_config c = {0, 30.0, 20.0, 60, 60, "bench/results"};
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0)
            c.quick = 1;
        else if (strcmp(argv[i], "--out") == 0 && i + 1 < argc)
            c.out_dir = argv[++i];
        else {
            fprintf(stderr, "usage: %s [--quick] [--out DIR]\n", argv[0]);
            return 2;
        }
    }
    if (c.quick) {
        c.warmup = 10.0;
        c.physics_time = 5.0;
        c.surface_frames = 20;
        c.whole_frames = 20;
    }
    mkdir(c.out_dir, 0755);

    char names[MAX_BACKENDS][64];
    memset(names, 0, sizeof names);
    lava_plugin_list(NULL, collect, NULL, names);

    backend_result results[MAX_BACKENDS];
    int n = 0;
    for (int i = 0; i < MAX_BACKENDS && names[i][0]; i++)
        if (measure_backend(names[i], &c, &results[n]) == 0)
            n++;

    char path[4096];
    snprintf(path, sizeof path, "%s/backends.csv", c.out_dir);
    FILE *csv = fopen(path, "w");
    if (!csv) {
        fprintf(stderr, "bench: %s: %s\n", path, strerror(errno));
        return 1;
    }
    fprintf(csv, "backend,physics_ms_per_sim_s,surface_ms_per_frame,triangles_per_frame,"
                 "frame_cpu_ms,peak_rss_mb\n");
    printf("\nbackends on the default theme, seed 1, after %.0f simulated s (%s run)\n",
           c.warmup, c.quick ? "quick" : "full");
    printf("  %-10s %16s %14s %12s %16s %10s\n", "backend", "physics ms/sim s",
           "surface ms/fr", "triangles", "frame CPU ms", "peak MB");
    for (int i = 0; i < n; i++) {
        backend_result *r = &results[i];
        printf("  %-10s %16.1f %14.2f %12.0f %16.2f %10.1f\n", r->name, r->physics_ms_per_sim_s,
               r->surface_ms_per_frame, r->triangles_per_frame, r->frame_cpu_ms,
               r->peak_rss_mb);
        fprintf(csv, "%s,%.3f,%.4f,%.0f,%.4f,%.2f\n", r->name, r->physics_ms_per_sim_s,
                r->surface_ms_per_frame, r->triangles_per_frame, r->frame_cpu_ms,
                r->peak_rss_mb);
    }
    fclose(csv);
    for (int i = 0; i < n; i++)
        if (strcmp(results[i].name, "particles") == 0) {
            for (int k = 0; k < n; k++)
                if (k != i && results[i].physics_ms_per_sim_s > 0)
                    printf("  %s / particles: physics %.3f, whole frame %.3f\n",
                           results[k].name,
                           results[k].physics_ms_per_sim_s / results[i].physics_ms_per_sim_s,
                           results[k].frame_cpu_ms / results[i].frame_cpu_ms);
            snprintf(path, sizeof path, "%s/particles_scaling.csv", c.out_dir);
            FILE *pcsv = fopen(path, "w");
            if (pcsv) {
                particles_scaling(&c, pcsv);
                fclose(pcsv);
            }
        }
    printf("\nCSV in %s/\n", c.out_dir);
    return 0;
}
