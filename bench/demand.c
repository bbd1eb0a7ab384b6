/* The view sizes the work. Three measurements on the default theme, seed 1:
   - CPU per whole headless frame at 200x300 and at 1920x1080, the same physics (the program
     in a child, the difference of a long and a one-frame run);
   - the view-sized surface (the program's own cell) against a fixed cell three times finer, both in
     600x900 headless frames of the same lamp: mean absolute pixel difference;
   - a physics-only run (fill_frame wanting nothing, as a hidden window or a headless physics
     run asks) against the steps alone, per backend, on two lamps that stay identical. */
#include "demand.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include "app.h"
#include "camera.h"
#include "image.h"
#include "lathe.h"
#include "stepper.h"
#include "surface.h"
#include "theme.h"

#define FINE_FACTOR 3.0              /* the fixed reference: cells this much smaller */
#define STEPS_PER_FRAME 4            /* 1/30 s of physics */

/* CPU ms per frame at a size: frames from a cold start at 30 per simulated second, less a
   one-frame run (start-up), the least of repeated runs (bench_frame_cpu); *noise is the
   repeat-to-repeat spread per frame, which a figure must clearly exceed to mean anything. */
static double frame_ms(const char *size, int frames, int reps, const char *png, double *noise)
{
    char *argv[] = {"lavalamp", "--headless", "--size", (char *)size, "--frames", "1",
                    "--rate", "30", "--output", (char *)png, NULL};
    double ms;
    if (bench_frame_cpu(argv, 10, frames, 3, reps, &ms, noise, NULL) != 0)
        return NAN;
    return ms;
}

/* The default theme's view-sized cell at 600x900, as the program computes it; 0 if the
   theme cannot be loaded. */
static double view_cell(void)
{
    static lava_theme theme;   /* large: off the stack */
    char path[4096], err[8192];
    if (lava_theme_find(LAVA_DEFAULT_THEME, path, sizeof path, err, sizeof err) != 0 ||
        lava_theme_load(path, &theme, err, sizeof err, NULL, NULL) != 0) {
        bench_progress("demand: %s", err);
        return 0.0;
    }
    lava_camera cam;
    double bottom, top, radius;
    lava_lathe_bounds(&theme, &bottom, &top, &radius);
    lava_camera_init(&cam, (float)bottom, (float)top, (float)radius, BENCH_FRAME_WIDTH,
                     BENCH_FRAME_HEIGHT);
    float p0[3] = {0, 0, 0}, p1[3] = {0, (float)theme.bottle.height, 0}, x, y0, y1;
    lava_camera_project(&cam, p0, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, &x, &y0);
    lava_camera_project(&cam, p1, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, &x, &y1);
    return lava_surface_cell_for_view(theme.bottle.height, fabs((double)y0 - y1),
                                      LAVA_SURFACE_PIXELS_PER_CELL);
}

/* Mean |a - b| over every channel of two PNGs of one size, in 1/255; -1 on failure. */
static double png_difference(const char *a, const char *b)
{
    unsigned char *pa = NULL, *pb = NULL;
    int wa, ha, wb, hb;
    char err[4096 + 256];
    double mean = -1.0;
    if (lava_image_read_png(a, &pa, &wa, &ha, err, sizeof err) == 0 &&
        lava_image_read_png(b, &pb, &wb, &hb, err, sizeof err) == 0 && wa == wb && ha == hb) {
        size_t n = (size_t)wa * (size_t)ha * 3;
        double sum = 0.0;
        for (size_t i = 0; i < n; i++)
            sum += abs((int)pa[i] - (int)pb[i]);
        mean = sum / (double)n;
    } else {
        bench_progress("demand: %s", err);
    }
    free(pa);
    free(pb);
    return mean;
}

/* Frames every `every` simulated seconds, view-sized and fine; the worst frame's mean
   difference and the mean over frames. */
static int surface_difference(int frames, double every, double fine_cell, double *worst,
                              double *mean)
{
    char dir[] = "/tmp/lavabench-demand-XXXXXX";
    if (!mkdtemp(dir))
        return -1;
    char view_pattern[64], fine_pattern[64], fine_set[64], count[16], scale[32];
    snprintf(view_pattern, sizeof view_pattern, "%s/view-%%d.png", dir);
    snprintf(fine_pattern, sizeof fine_pattern, "%s/fine-%%d.png", dir);
    snprintf(fine_set, sizeof fine_set, "grid_cell=%.6f", fine_cell);
    snprintf(count, sizeof count, "%d", frames);
    snprintf(scale, sizeof scale, "%g", every);
    char *view[] = {"lavalamp", "--headless", "--size", "600x900", "--time-scale", scale,
                    "--rate", "1", "--frames", count, "--output", view_pattern, NULL};
    char *fine[] = {"lavalamp", "--headless", "--size", "600x900", "--time-scale", scale,
                    "--rate", "1", "--frames", count, "--set", fine_set, "--output",
                    fine_pattern, NULL};
    double cpu;
    int rc = bench_run_program(view, 12, &cpu, NULL, NULL) == 0 &&
             bench_run_program(fine, 14, &cpu, NULL, NULL) == 0 ? 0 : -1;
    *worst = 0.0;
    *mean = 0.0;
    for (int f = 1; f <= frames; f++) {
        char a[96], b[96];
        snprintf(a, sizeof a, "%s/view-%d.png", dir, f);
        snprintf(b, sizeof b, "%s/fine-%d.png", dir, f);
        double d = rc == 0 ? png_difference(a, b) : -1.0;
        if (d < 0.0)
            rc = -1;
        *worst = fmax(*worst, d);
        *mean += d / frames;
        unlink(a);
        unlink(b);
    }
    rmdir(dir);
    return rc;
}

/* CPU of physics-only frames over CPU of the same steps alone, on two identical lamps run
   in alternating chunks (so a busy machine slows both alike). */
static double physics_only_ratio(const char *name, const bench_config *c)
{
    lava_session with_frames, bare;
    char err[8192];
    if (bench_scene_open(&with_frames, name, LAVA_QUALITY_BACKEND_DEFAULT,
                         NULL, 0, BENCH_SEED, err, sizeof err) != 0)
        return -1.0;
    if (bench_scene_open(&bare, name, LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0, BENCH_SEED, err,
                         sizeof err) != 0) {
        bench_scene_close(&with_frames);
        return -1.0;
    }
    const lava_backend *be = &with_frames.plugin.backend;
    bench_scene_run(&with_frames, c->warmup);
    bench_scene_run(&bare, c->warmup);
    lava_demand nothing = {.struct_size = sizeof nothing, .wants = 0,
                           .viewport_width = BENCH_FRAME_WIDTH,
                           .viewport_height = BENCH_FRAME_HEIGHT,
                           .frame_budget = 1.0 / BENCH_FRAME_RATE};
    int chunks = 10, frames = (int)lround(c->physics_time * BENCH_FRAME_RATE / chunks);
    double spent_frames = 0.0, spent_bare = 0.0;
    for (int k = 0; k < chunks; k++) {
        double t0 = bench_cpu_now();
        for (int f = 0; f < frames; f++) {
            for (int i = 0; i < STEPS_PER_FRAME; i++)
                be->step(with_frames.sim, LAVA_PHYSICS_STEP);
            lava_frame frame;
            memset(&frame, 0, sizeof frame);
            frame.struct_size = sizeof frame;
            be->fill_frame(with_frames.sim, &nothing, &frame);
        }
        double t1 = bench_cpu_now();
        for (int f = 0; f < frames; f++)
            for (int i = 0; i < STEPS_PER_FRAME; i++)
                be->step(bare.sim, LAVA_PHYSICS_STEP);
        spent_frames += t1 - t0;
        spent_bare += bench_cpu_now() - t1;
    }
    bench_scene_close(&with_frames);
    bench_scene_close(&bare);
    return spent_bare > 0.0 ? spent_frames / spent_bare : -1.0;
}

static void collect_name(void *user, const lava_plugin *p)
{
    char (*names)[64] = user;
    for (int i = 0; i < BENCH_MAX_BACKENDS; i++)
        if (!names[i][0]) {
            snprintf(names[i], 64, "%s", p->backend.name);
            return;
        }
}

int bench_demand(const bench_config *c)
{
    /* Enough frames that a small frame's work outweighs the start-up's jitter (a few ms). */
    int frames = c->quick ? 150 : 300, reps = c->quick ? 4 : 7;
    char png[] = "/tmp/lavabench-XXXXXX.png";
    int fd = mkstemps(png, 4);
    if (fd < 0)
        return -1;
    close(fd);
    bench_progress("demand: %d headless frames at 200x300 and at 1920x1080", frames);
    double small_noise = NAN, large_noise = NAN;
    double small = frame_ms("200x300", frames, reps, png, &small_noise);
    bench_poll();
    double large = frame_ms("1920x1080", c->quick ? 40 : frames, reps, png, &large_noise);
    bench_poll();
    unlink(png);

    double cell = view_cell();
    int diff_frames = c->quick ? 3 : 8;
    double every = c->quick ? 20.0 : 15.0, worst = -1.0, mean = -1.0;
    bench_poll();
    bench_progress("demand: %d frames, view-sized surface against cells %.0fx finer",
                   diff_frames, FINE_FACTOR);
    int diff_rc = cell > 0.0 ? surface_difference(diff_frames, every, cell / FINE_FACTOR,
                                                  &worst, &mean) : -1;

    char path[4096];
    snprintf(path, sizeof path, "%s/demand.csv", c->out_dir);
    FILE *csv = fopen(path, "w");
    printf("\nthe view sizes the work (default theme, seed %d)\n", BENCH_SEED);
    /* A difference under twice the spread is not resolved: said, not clamped. */
    int resolved = small > 2 * small_noise && large > 2 * large_noise;
    double ratio = small / large;
    printf("  whole frame CPU: 200x300 %.3f ms (+-%.3f), 1920x1080 %.2f ms (+-%.2f), ratio "
           "%.3f (goal <= 0.25)%s\n", small, small_noise, large, large_noise, ratio,
           resolved ? "" : "  NOT RESOLVED: within the repeat-to-repeat noise");
    printf("  view-sized surface (cell %.3f cm) against %.3f cm, %d frames at 600x900: mean "
           "|difference| %.3f/255, worst frame %.3f/255 (goal < 2/255)%s\n", cell,
           cell / FINE_FACTOR, diff_frames, mean, worst, diff_rc ? " (a run failed)" : "");
    if (csv) {
        fprintf(csv, "measure,value\nframe_cpu_ms_200x300,%.4f\nframe_cpu_noise_ms_200x300,%.4f\n"
                     "frame_cpu_ms_1920x1080,%.4f\nframe_cpu_noise_ms_1920x1080,%.4f\n"
                     "small_over_large,%.4f\nframes_resolved,%d\nview_cell_cm,%.4f\n"
                     "fine_cell_cm,%.4f\nmean_pixel_difference_255,%.4f\n"
                     "worst_frame_difference_255,%.4f\n",
                small, small_noise, large, large_noise, ratio, resolved, cell,
                cell / FINE_FACTOR, mean, worst);
    }
    char names[BENCH_MAX_BACKENDS][64];
    memset(names, 0, sizeof names);
    lava_plugin_list(NULL, collect_name, NULL, names);
    printf("  physics-only frames (nothing wanted) against the steps alone (goal <= 1.10):\n");
    for (int b = 0; b < BENCH_MAX_BACKENDS && names[b][0]; b++) {
        bench_poll();
        bench_progress("demand: %s physics-only frames", names[b]);
        double r = physics_only_ratio(names[b], c);
        printf("    %-10s %.3f\n", names[b], r);
        if (csv)
            fprintf(csv, "physics_only_over_physics_%s,%.4f\n", names[b], r);
    }
    if (csv)
        fclose(csv);
    return isnan(small) || isnan(large) || diff_rc != 0 ? -1 : 0;
}
