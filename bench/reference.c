/* The live looks against the ray-traced reference (docs/BENCHMARKS.md, "The looks against
   the ray tracer"): the default lamp at one seeded moment drawn by each live look and ray
   traced, each compared with the ray-traced image over the lamp's pixels, beside what the
   frame costs; and the ray tracer's own convergence, its image against one of four times the
   samples. reference.csv, reference.png. */
#include "bench_private.h"

#include <ctype.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "image.h"
#include "session.h"

/* 30 simulated seconds in: the wax has risen, the pool is low, blobs are about. */
#define REF_FRAMES "900"
#define REF_SIZE_FULL "300x450"
#define REF_SIZE_QUICK "100x150"
#define REF_SAMPLES_FULL 64
#define REF_SAMPLES_QUICK 8

/* SSIM (Wang et al. 2004) of luma over 11x11 Gaussian windows (sigma 1.5), the usual
   constants for 8-bit images; the mean over the windows centred on the mask's pixels. */
#define SSIM_RADIUS 5
#define SSIM_SIGMA 1.5

static double luma(const unsigned char *p)
{
    return 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
}

static double ssim_masked(const unsigned char *a, const unsigned char *b, int w, int h,
                          const unsigned char *mask)
{
    double g[2 * SSIM_RADIUS + 1], gs = 0.0;
    for (int i = -SSIM_RADIUS; i <= SSIM_RADIUS; i++)
        gs += g[i + SSIM_RADIUS] = exp(-0.5 * i * i / (SSIM_SIGMA * SSIM_SIGMA));
    const double c1 = (0.01 * 255) * (0.01 * 255), c2 = (0.03 * 255) * (0.03 * 255);
    double sum = 0.0;
    long n = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            if (!mask[(size_t)y * w + x])
                continue;
            double ma = 0, mb = 0, aa = 0, bb = 0, ab = 0, ws = 0;
            for (int dy = -SSIM_RADIUS; dy <= SSIM_RADIUS; dy++)
                for (int dx = -SSIM_RADIUS; dx <= SSIM_RADIUS; dx++) {
                    int xx = x + dx, yy = y + dy;
                    if (xx < 0 || yy < 0 || xx >= w || yy >= h)
                        continue;
                    double k = g[dx + SSIM_RADIUS] * g[dy + SSIM_RADIUS] / (gs * gs);
                    double p = luma(&a[((size_t)yy * w + xx) * 3]),
                           q = luma(&b[((size_t)yy * w + xx) * 3]);
                    ma += k * p;
                    mb += k * q;
                    aa += k * p * p;
                    bb += k * q * q;
                    ab += k * p * q;
                    ws += k;
                }
            ma /= ws;
            mb /= ws;
            double va = aa / ws - ma * ma, vb = bb / ws - mb * mb, cov = ab / ws - ma * mb;
            sum += (2 * ma * mb + c1) * (2 * cov + c2) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
            n++;
        }
    return n ? sum / n : NAN;
}

/* CIELAB of an sRGB pixel (D65). */
static void lab(const unsigned char *p, double out[3])
{
    double c[3];
    for (int k = 0; k < 3; k++) {
        double v = p[k] / 255.0;
        c[k] = v <= 0.04045 ? v / 12.92 : pow((v + 0.055) / 1.055, 2.4);
    }
    double xyz[3] = {(0.4124 * c[0] + 0.3576 * c[1] + 0.1805 * c[2]) / 0.95047,
                     0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2],
                     (0.0193 * c[0] + 0.1192 * c[1] + 0.9505 * c[2]) / 1.08883};
    double f[3];
    for (int k = 0; k < 3; k++)
        f[k] = xyz[k] > 216.0 / 24389.0 ? cbrt(xyz[k]) : (24389.0 / 27.0 * xyz[k] + 16.0) / 116.0;
    out[0] = 116.0 * f[1] - 16.0;
    out[1] = 500.0 * (f[0] - f[1]);
    out[2] = 200.0 * (f[1] - f[2]);
}

/* Mean CIE76 colour difference (Delta E*ab) over the mask. */
static double delta_e_masked(const unsigned char *a, const unsigned char *b, int w, int h,
                             const unsigned char *mask)
{
    double sum = 0.0;
    long n = 0;
    for (size_t i = 0; i < (size_t)w * h; i++) {
        if (!mask[i])
            continue;
        double p[3], q[3];
        lab(&a[i * 3], p);
        lab(&b[i * 3], q);
        sum += sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                    (p[2] - q[2]) * (p[2] - q[2]));
        n++;
    }
    return n ? sum / n : NAN;
}

/* The lamp's pixels: inside its outline (base, glass, cap), row by row from the outline's
   points in the plane across the view, projected as the program's first view frames it. */
static unsigned char *lamp_mask(int w, int h)
{
    lava_session s;
    char err[8192];
    if (bench_scene_open(&s, NULL, LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0, BENCH_SEED, err,
                         sizeof err) != 0)
        return NULL;
    lava_camera cam;
    lava_session_camera(&s, w, h, &cam);
    unsigned char *mask = calloc((size_t)w * h, 1);
    int *left = malloc(sizeof(int) * h), *right = malloc(sizeof(int) * h);
    if (mask && left && right) {
        for (int y = 0; y < h; y++) {
            left[y] = w;
            right[y] = -1;
        }
        double y0, y1;
        lava_lathe_bounds(&s.theme, &y0, &y1, NULL);
        for (double yy = y0; yy <= y1; yy += (y1 - y0) / (8.0 * h)) {
            double r = lava_lathe_silhouette_radius(&s.theme, yy);
            for (int side = -1; side <= 1; side += 2) {
                const float q[3] = {(float)(side * r), (float)yy, 0.0f};
                float sx, sy;
                if (lava_camera_project(&cam, q, w, h, &sx, &sy) != 0 || sy < 0.0f || sy >= h)
                    continue;
                int row = (int)sy, col = (int)lroundf(sx);
                left[row] = col < left[row] ? col : left[row];
                right[row] = col > right[row] ? col : right[row];
            }
        }
        for (int y = 0; y < h; y++)
            for (int x = left[y] < 0 ? 0 : left[y]; x <= right[y] && x < w; x++)
                mask[(size_t)y * w + x] = 1;
    }
    free(left);
    free(right);
    bench_scene_close(&s);
    return mask;
}

/* One frame of the default lamp in `look` (samples > 0: ray traced with that many on one
   thread) into path: 0, and for a traced frame its CPU seconds as --fps reports them; -1 if
   the program failed. */
static int frame(const char *look, int samples, const char *size, const char *path,
                 const char *log, double *cpu)
{
    char count[16];
    snprintf(count, sizeof count, "%d", samples);
    char *argv[] = {"lavalamp", "--headless", "--seed", "1", "--frames", REF_FRAMES, "--rate",
                    "30", "--size", (char *)size, "--look", (char *)look, "--output",
                    (char *)path, "--fps", "--samples", count, "--threads", "1", NULL};
    int argc = samples > 0 ? 19 : 15;
    double run_cpu;
    *cpu = NAN;
    if (bench_run_program(argv, argc, &run_cpu, NULL, log) != 0)
        return -1;
    FILE *f = fopen(log, "r");
    char line[512];
    while (f && fgets(line, sizeof line, f)) {
        const char *at = strstr(line, " s (");
        double v;
        if (strstr(line, "ray traced") && at && sscanf(at, " s (%lf", &v) == 1)
            *cpu = v;
    }
    if (f)
        fclose(f);
    return 0;
}

typedef struct reference_row {
    const char *look;
    int samples;
    double seconds, distance, delta_e;
} reference_row;

void bench_look_reference(const bench_config *c)
{
    const char *size = c->quick ? REF_SIZE_QUICK : REF_SIZE_FULL;
    const int n = c->quick ? REF_SAMPLES_QUICK : REF_SAMPLES_FULL;
    int w = 0, h = 0;
    sscanf(size, "%dx%d", &w, &h);
    FILE *csv = bench_open_csv(c, "reference.csv");
    if (!csv)
        return;
    fprintf(csv, "look,samples,cpu_s_per_frame,ssim_distance,delta_e\n");
    printf("\nthe live looks against the ray tracer: the default lamp at 30 simulated s, %s, "
           "seed 1; 1 - SSIM of luma and mean Delta E*ab over the lamp's pixels, against the "
           "ray-traced image at %d samples (itself against %d)\n", size, 4 * n, 4 * n);
    reference_row rows[] = {
        {"plain", 0, NAN, NAN, NAN}, {"lit", 0, NAN, NAN, NAN}, {"full", 0, NAN, NAN, NAN},
        {"raytrace", n / 4 > 0 ? n / 4 : 1, NAN, NAN, NAN}, {"raytrace", n, NAN, NAN, NAN},
        {"raytrace", 4 * n, NAN, NAN, NAN},
    };
    const int count = (int)(sizeof rows / sizeof rows[0]), reference = count - 1;
    char dir[] = "/tmp/lavabench-ref-XXXXXX";
    if (!mkdtemp(dir)) {
        fclose(csv);
        return;
    }
    unsigned char *img[sizeof rows / sizeof rows[0]] = {NULL};
    char path[sizeof rows / sizeof rows[0]][128], log[128];
    snprintf(log, sizeof log, "%s/log", dir);
    for (int i = count - 1; i >= 0; i--) {
        snprintf(path[i], sizeof path[i], "%s/%d.png", dir, i);
        bench_progress("reference: %s%s%.0d at %s", rows[i].look, rows[i].samples ? " " : "",
                       rows[i].samples, size);
        double cpu;
        int ran = frame(rows[i].look, rows[i].samples, size, path[i], log, &cpu) == 0;
        rows[i].seconds = cpu;
        char err[512];
        int iw, ih;
        if (ran &&
            (lava_image_read_png(path[i], &img[i], &iw, &ih, err, sizeof err) != 0 || iw != w ||
             ih != h)) {
            free(img[i]);
            img[i] = NULL;
        }
        unlink(path[i]);
        bench_poll();
    }
    unsigned char *mask = lamp_mask(w, h);
    /* A live look's frame costs what bench_frame_cpu finds at this size (a run of 1 + 60
       frames less a run of 1); a traced frame, the CPU its tracing took. */
    for (int i = 0; i < count; i++) {
        if (mask && img[i] && img[reference] && i != reference) {
            rows[i].distance = 1.0 - ssim_masked(img[i], img[reference], w, h, mask);
            rows[i].delta_e = delta_e_masked(img[i], img[reference], w, h, mask);
        }
        if (rows[i].samples)
            continue;
        char *argv[] = {"lavalamp", "--headless", "--seed", "1", "--frames", "1", "--rate", "30",
                        "--size", (char *)size, "--look", (char *)rows[i].look, "--output",
                        path[i], NULL};
        double ms, noise;
        rows[i].seconds = bench_frame_cpu(argv, 14, 60, 2, 3, &ms, &noise, NULL) == 0
                              ? ms / 1000.0 : NAN;
        unlink(path[i]);
    }
    unlink(log);
    rmdir(dir);
    printf("  %-10s %8s %14s %10s %10s\n", "look", "samples", "CPU s a frame", "1 - SSIM",
           "Delta E");
    bench_plot_point pts[sizeof rows / sizeof rows[0]];
    char labels[sizeof rows / sizeof rows[0]][64];
    int k = 0;
    for (int i = 0; i < count; i++) {
        printf("  %-10s %8d %14.4f %10.4f %10.2f\n", rows[i].look, rows[i].samples,
               rows[i].seconds, rows[i].distance, rows[i].delta_e);
        fprintf(csv, "%s,%d,%.4f,%.5f,%.3f\n", rows[i].look, rows[i].samples, rows[i].seconds,
                rows[i].distance, rows[i].delta_e);
        if (i == reference)
            continue;
        if (rows[i].samples)
            snprintf(labels[k], sizeof labels[k], "RAYTRACE %d", rows[i].samples);
        else
            snprintf(labels[k], sizeof labels[k], "%s", rows[i].look);
        for (char *q = labels[k]; *q; q++)
            *q = (char)toupper((unsigned char)*q);
        pts[k++] = (bench_plot_point){rows[i].seconds * 1000.0, rows[i].delta_e, NAN, NAN};
    }
    fclose(csv);
    char plot[4096 + 32], err[512];
    snprintf(plot, sizeof plot, "%s/reference.png", c->out_dir);
    if (bench_plot_reference(plot, labels, pts, k, err, sizeof err) != 0)
        bench_progress("reference: %s", err);
    for (int i = 0; i < count; i++)
        free(img[i]);
    free(mask);
}
