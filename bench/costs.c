/* What each backend and level costs: physics and surface (here, or from its long run), whole
   frames of the program in a child, and the particles and mesh scaling studies. */
#include "bench_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "app.h"
#include "scene.h"
#include "stepper.h"

/* CPU seconds per simulated second of physics alone. */
static double time_physics(lava_session *s, double seconds)
{
    double t0 = bench_cpu_now();
    bench_scene_run(s, seconds);
    return (bench_cpu_now() - t0) / seconds;
}

int bench_run_program(char **argv, int argc, double *cpu_s, double *rss_mb, const char *log)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0)
        return -1;
    if (pid == 0) {
        if (!freopen("/dev/null", "w", stdout) || (log && !freopen(log, "w", stderr)))
            _exit(1);
        int rc = lava_app_main(argc, argv);
        fflush(NULL);   /* _exit flushes nothing, and stderr into a file is buffered */
        _exit(rc);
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
        if (bench_run_program(argv, argc, &cpu, NULL, NULL) != 0)
            return -1;
        lo_one = fmin(lo_one, cpu);
        hi_one = fmax(hi_one, cpu);
        snprintf(count, sizeof count, "%d", 1 + frames);
        if (bench_run_program(argv, argc, &cpu, &mb, NULL) != 0)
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
static void apply_timing(bench_level_cost *r, const bench_level_timing *t)
{
    r->physics_ms_per_sim_s = t->physics_cpu_s / t->physics_sim_s * 1000.0;
    r->surface_ms_per_frame = t->surface_cpu_s / t->surface_frames * 1000.0;
    r->triangles_per_frame = t->triangles / t->surface_frames;
}

/* A level's cost. Its physics and surface come from its long run when one goes on beside
   (long_times_it: applied once the runs are done), else from a timing run of its own here. */
static int measure_level(const char *name, lava_quality q, const bench_config *c,
                         int long_times_it, bench_level_cost *r)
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

double bench_level_cost_ms(const bench_level_cost *r)
{
    return r->done ? r->physics_ms_per_sim_s + r->surface_ms_per_frame * BENCH_FRAME_RATE : NAN;
}

/* The substeps the backend's integrator has taken so far (0 without get_stats). */
static uint64_t scene_substeps(lava_session *s)
{
    lava_stats st;
    memset(&st, 0, sizeof st);
    st.struct_size = sizeof st;
    if (s->plugin.backend.get_stats)
        s->plugin.backend.get_stats(s->sim, &st);
    return st.substeps;
}

/* The cell list should keep the cost per particle flat. */
void bench_particles_scaling(const bench_config *c)
{
    const int counts[] = {250, 1000, 4000, 16000};
    double seconds = c->quick ? 0.5 : 2.0;
    FILE *csv = bench_open_csv(c, "particles_scaling.csv");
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

/* Blobs out of the pool, their count forced by the backend's `blob_count`
   parameter. */
void bench_mesh_blobs(const bench_config *c)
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
    FILE *csv = bench_open_csv(c, "mesh_blobs.csv");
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

void bench_costs_measure(const bench_config *c, bench_figures *fig)
{
    for (int b = 0; b < fig->n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT && fig->selected[b]; q++)
            measure_level(fig->names[b], (lava_quality)q, c, (c->sections & BENCH_LONG) != 0,
                          &fig->cost[b][q]);
    bench_stage_profile(c, fig);
}

/* Each look, and each with one of its effects left out (--look TIER-EFFECT): an effect's cost
   is the look's frame less the frame without it; the lit wax's (the light past the wax and
   the wax lit by it) is lit without its lens and room light, less plain. */
static const char *const look_runs[] = {"plain", "lit-lens-room", "lit-lens", "lit-room", "lit",
                                        "full-liquid", "full-bloom", "full"};
enum { RUN_PLAIN, RUN_LIT_BARE, RUN_LIT_NO_LENS, RUN_LIT_NO_ROOM, RUN_LIT, RUN_FULL_NO_LIQUID,
       RUN_FULL_NO_BLOOM, RUN_FULL, RUN_COUNT };

static const struct {
    const char *name, *what;
    int with, without;
} look_effects[] = {
    {"lit wax", "the light past the wax, the wax lit by it", RUN_LIT_BARE, RUN_PLAIN},
    {"lens", "the bottle a lens (lit)", RUN_LIT, RUN_LIT_NO_LENS},
    {"room", "the table and the room lit as the wax lets through (lit)", RUN_LIT,
     RUN_LIT_NO_ROOM},
    {"liquid", "the liquid's glow in the wax's shadow (full)", RUN_FULL, RUN_FULL_NO_LIQUID},
    {"bloom", "light scattered about the bright parts (full)", RUN_FULL, RUN_FULL_NO_BLOOM},
};

#define RENDER_STAGES (LAVA_STAGE_COUNT + 1)   /* the renderer's (lava_draw_stage), the present */
static const char *const render_stage_names[RENDER_STAGES] = {LAVA_DRAW_STAGE_NAMES, "present"};

/* The program's own --fps account of where a frame's drawing goes ("render stages" in its
   log): ms a frame per stage into ms; how many frames it timed, or 0. */
static int read_render_stages(const char *log, double ms[RENDER_STAGES])
{
    FILE *f = fopen(log, "r");
    char line[1024];
    int timed = 0;
    while (f && fgets(line, sizeof line, f)) {
        const char *p = strstr(line, "render stages, ms a frame over ");
        if (!p || sscanf(p, "render stages, ms a frame over %d", &timed) != 1)
            continue;
        for (int i = 0; i < RENDER_STAGES; i++) {
            char key[32];
            snprintf(key, sizeof key, "  %s ", render_stage_names[i]);
            const char *k = strstr(p, key);
            ms[i] = k ? atof(k + strlen(key)) : NAN;
        }
    }
    if (f)
        fclose(f);
    return timed;
}

/* Where a frame's drawing goes, stage by stage, in each look at each size: the program's
   --fps account of the frames it timed (each stage finished before the next), headless, so
   the present is nothing; render_stages.csv. */
static void bench_render_stages(const bench_config *c, const char *const *looks, int look_count,
                                const char *const *sizes, int size_count, const char *out)
{
    FILE *csv = bench_open_csv(c, "render_stages.csv");
    char log[] = "/tmp/lavabench-XXXXXX.log";
    int fd = csv ? mkstemps(log, 4) : -1;
    if (fd < 0) {
        if (csv)
            fclose(csv);
        return;
    }
    close(fd);
    fprintf(csv, "look,size,timed_frames");
    printf("\nwhere a headless frame's drawing goes, ms a frame (--fps's timed frames, each "
           "stage finished before the next)\n  %-14s %-10s", "look", "size");
    for (int i = 0; i < RENDER_STAGES; i++) {
        char column[32];
        snprintf(column, sizeof column, "%s", render_stage_names[i]);
        for (char *sp = strchr(column, ' '); sp; sp = strchr(sp, ' '))
            *sp = '_';
        fprintf(csv, ",%s_ms", column);
        printf(" %10s", render_stage_names[i]);
    }
    fputc('\n', csv);
    printf("\n");
    int frames = c->quick ? 60 : 300;
    char count[16];
    snprintf(count, sizeof count, "%d", frames);
    for (int z = 0; z < size_count; z++)
        for (int k = 0; k < look_count; k++) {
            char *argv[] = {"lavalamp", "--headless", "--look", (char *)looks[k], "--size",
                            (char *)sizes[z], "--seed", "1", "--frames", count, "--rate", "30",
                            "--fps", "--output", (char *)out, NULL};
            double cpu, ms[RENDER_STAGES];
            int timed = bench_run_program(argv, 15, &cpu, NULL, log) == 0
                            ? read_render_stages(log, ms) : 0;
            if (!timed) {
                bench_progress("render stages: %s at %s: no stages reported", looks[k],
                               sizes[z]);
                continue;
            }
            fprintf(csv, "%s,%s,%d", looks[k], sizes[z], timed);
            printf("  %-14s %-10s", looks[k], sizes[z]);
            for (int i = 0; i < RENDER_STAGES; i++) {
                fprintf(csv, ",%.3f", ms[i]);
                printf(" %10.2f", ms[i]);
            }
            fputc('\n', csv);
            printf("\n");
            bench_poll();
        }
    unlink(log);
    fclose(csv);
}

void bench_look_costs(const bench_config *c)
{
    static const char *const sizes[] = {"600x900", "1920x1080"};
    int frames = c->quick ? 60 : 300;
    FILE *csv = bench_open_csv(c, "looks.csv");
    FILE *effects = csv ? bench_open_csv(c, "look_effects.csv") : NULL;
    if (!effects) {
        if (csv)
            fclose(csv);
        return;
    }
    fprintf(csv, "look,size,frame_cpu_ms,noise_ms,to_plain\n");
    fprintf(effects, "effect,size,frame_cpu_ms,noise_ms\n");
    printf("\nwhat each look and each of its effects costs: whole headless frames of the default "
           "lamp from a cold start, %d frames at 30 a simulated second, CPU of all threads\n",
           frames);
    char out[] = "/tmp/lavabench-XXXXXX.png";
    int fd = mkstemps(out, 4);
    if (fd < 0) {
        fclose(csv);
        fclose(effects);
        return;
    }
    close(fd);
    for (size_t z = 0; z < sizeof sizes / sizeof sizes[0]; z++) {
        double ms[RUN_COUNT], noise[RUN_COUNT];
        printf("  %-14s %-10s %13s %10s %9s\n", "look", "size", "ms a frame", "noise ms",
               "to plain");
        for (int k = 0; k < RUN_COUNT; k++) {
            bench_progress("looks: %s at %s, %d headless frames", look_runs[k], sizes[z],
                           frames);
            char *argv[] = {"lavalamp", "--headless", "--look", (char *)look_runs[k], "--size",
                            (char *)sizes[z], "--seed", "1", "--frames", "1", "--rate", "30",
                            "--output", out, NULL};
            ms[k] = noise[k] = NAN;
            if (bench_frame_cpu(argv, 14, frames, 2, c->quick ? 2 : 4, &ms[k], &noise[k],
                                NULL) != 0)
                bench_progress("looks: %s at %s: the program failed", look_runs[k], sizes[z]);
            printf("  %-14s %-10s %13.2f %10.2f %9.2f\n", look_runs[k], sizes[z], ms[k],
                   noise[k], ms[k] / ms[RUN_PLAIN]);
            fprintf(csv, "%s,%s,%.3f,%.3f,%.3f\n", look_runs[k], sizes[z], ms[k], noise[k],
                    ms[k] / ms[RUN_PLAIN]);
            bench_poll();
        }
        printf("  %-8s %-10s %13s %10s  %s\n", "effect", "size", "ms a frame", "noise ms",
               "what it is");
        for (size_t e = 0; e < sizeof look_effects / sizeof look_effects[0]; e++) {
            int w = look_effects[e].with, wo = look_effects[e].without;
            double d = ms[w] - ms[wo], n = noise[w] + noise[wo];
            printf("  %-8s %-10s %13.2f %10.2f  %s\n", look_effects[e].name, sizes[z], d, n,
                   look_effects[e].what);
            fprintf(effects, "%s,%s,%.3f,%.3f\n", look_effects[e].name, sizes[z], d, n);
        }
    }
    fclose(csv);
    fclose(effects);
    static const char *const staged[] = {"plain", "lit", "full"};
    bench_render_stages(c, staged, 3, sizes, 2, out);
    unlink(out);
}

/* The rows an earlier run left for backends this run does not measure (--backend), so a
   partial run keeps every backend's profile, as the other CSVs do. */
static void earlier_stage_rows(const bench_config *c, const bench_figures *fig, char *rows,
                              size_t size)
{
    char path[4096 + 64], line[256];
    snprintf(path, sizeof path, "%s/stages.csv", c->out_dir);
    FILE *f = fopen(path, "r");
    size_t used = 0;
    rows[0] = '\0';
    while (f && fgets(line, sizeof line, f)) {
        char name[64] = "";
        sscanf(line, "%63[^,]", name);
        int b = bench_backend_index((char (*)[64])fig->names, fig->n, name);
        if (b < 0 || fig->selected[b] || used + strlen(line) >= size)
            continue;
        memcpy(rows + used, line, strlen(line) + 1);
        used += strlen(line);
    }
    if (f)
        fclose(f);
}

void bench_stage_profile(const bench_config *c, const bench_figures *fig)
{
    static char earlier[1 << 16];
    earlier_stage_rows(c, fig, earlier, sizeof earlier);
    FILE *csv = bench_open_csv(c, "stages.csv");
    if (!csv)
        return;
    fprintf(csv, "backend,level,stage,share\n%s", earlier);
    printf("\nwhere each default level's physics time goes (its step's stages, %.0f simulated s "
           "from rest)\n", c->warmup);
    for (int b = 0; b < fig->n; b++) {
        if (!fig->selected[b])
            continue;
        lava_session s;
        char err[8192];
        if (bench_scene_open(&s, fig->names[b], LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0,
                             BENCH_SEED, err, sizeof err) != 0) {
            bench_progress("%s stages: %s", fig->names[b], err);
            continue;
        }
        bench_scene_run(&s, c->warmup);
        lava_stats st;
        lava_session_stats(&s, &st);
        double total = 0;
        for (uint32_t i = 0; i < st.stage_count; i++)
            total += st.stages[i].seconds;
        const char *level = lava_cli_quality_name(bench_default_level(fig->names[b]));
        printf("  %-10s %-7s", fig->names[b], level);
        for (uint32_t i = 0; i < st.stage_count && total > 0; i++) {
            double share = st.stages[i].seconds / total;
            printf(" %s %.0f%%", st.stages[i].name, 100.0 * share);
            fprintf(csv, "%s,%s,%s,%.4f\n", fig->names[b], level, st.stages[i].name, share);
        }
        printf(st.stage_count ? "\n" : " (no stages reported)\n");
        bench_scene_close(&s);
    }
    fclose(csv);
}

void bench_costs_from_long_runs(const bench_config *c, bench_figures *fig)
{
    /* None timed them, if the runs could not start. */
    for (int b = 0; b < fig->n && (c->sections & BENCH_COSTS) && (c->sections & BENCH_LONG); b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT && fig->selected[b]; q++) {
            bench_level_cost *r = &fig->cost[b][q];
            if (!r->done)
                continue;
            if (fig->timing[b][q].done) {
                apply_timing(r, &fig->timing[b][q]);
            } else {
                r->done = 0;
                bench_progress("%s %s: no cost: its long run did not finish", fig->names[b],
                               lava_cli_quality_name((lava_quality)q));
            }
        }
}
