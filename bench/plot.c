/* The bench's plots, drawn into an RGB buffer with labels in the renderer's 5x7 font:
   error against cost (log-log axes, one coloured polyline per backend through its quality
   levels L M H U, the default level ringed, each error's 90% interval a bar; ultra is the
   reference, error 0, on the bottom edge), and error against each resolution knob. */
#include "bench.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "image.h"
#include "video/render.h"

static const unsigned char palette[][3] = {
    {220, 60, 40}, {40, 110, 220}, {30, 160, 70}, {200, 140, 20}, {150, 60, 190}};

#define W 900
#define H 600
#define LEFT 90
#define RIGHT 30
#define TOP 40
#define BOTTOM 70

typedef struct canvas {
    unsigned char *rgb;
} canvas;

/* A white W x H canvas; 0, or -1 with err set. */
static int canvas_open(canvas *c, const char *path, char *err, size_t err_size)
{
    c->rgb = malloc((size_t)W * H * 3);
    if (!c->rgb) {
        snprintf(err, err_size, "%s: out of memory", path);
        return -1;
    }
    memset(c->rgb, 255, (size_t)W * H * 3);
    return 0;
}

/* Writes the canvas as a PNG at path and frees it; 0, or -1 with err set. */
static int canvas_close(canvas *c, const char *path, char *err, size_t err_size)
{
    int rc = lava_image_write_png(path, c->rgb, W, H, err, err_size);
    free(c->rgb);
    return rc;
}

static void put(canvas *c, int x, int y, const unsigned char col[3])
{
    if (x < 0 || y < 0 || x >= W || y >= H)
        return;
    memcpy(c->rgb + 3 * ((size_t)y * W + x), col, 3);
}

static void line(canvas *c, int x0, int y0, int x1, int y1, const unsigned char col[3],
                 int thick)
{
    int n = abs(x1 - x0) > abs(y1 - y0) ? abs(x1 - x0) : abs(y1 - y0);
    for (int i = 0; i <= n; i++) {
        int x = n ? x0 + (x1 - x0) * i / n : x0, y = n ? y0 + (y1 - y0) * i / n : y0;
        for (int dy = -thick / 2; dy <= thick / 2; dy++)
            for (int dx = -thick / 2; dx <= thick / 2; dx++)
                put(c, x + dx, y + dy, col);
    }
}

static void text(canvas *c, int x, int y, const char *s, const unsigned char col[3], int scale)
{
    for (; *s; s++, x += (LAVA_FONT_W + 1) * scale) {
        unsigned char rows[LAVA_FONT_H];
        lava_font_glyph((unsigned char)*s, rows);
        for (int r = 0; r < LAVA_FONT_H; r++)
            for (int b = 0; b < LAVA_FONT_W; b++)
                if (rows[r] & (1u << (LAVA_FONT_W - 1 - b)))
                    for (int dy = 0; dy < scale; dy++)
                        for (int dx = 0; dx < scale; dx++)
                            put(c, x + b * scale + dx, y + r * scale + dy, col);
    }
}

/* A vertical interval bar from y0 to y1 with caps. */
static void bar(canvas *c, int x, int y0, int y1, const unsigned char col[3])
{
    line(c, x, y0, x, y1, col, 1);
    line(c, x - 4, y0, x + 4, y0, col, 1);
    line(c, x - 4, y1, x + 4, y1, col, 1);
}

static void marker(canvas *c, int x, int y, int r, const unsigned char col[3], int filled)
{
    for (int dy = -r; dy <= r; dy++)
        for (int dx = -r; dx <= r; dx++) {
            int d = dx * dx + dy * dy;
            if (d <= r * r && (filled || d >= (r - 2) * (r - 2)))
                put(c, x + dx, y + dy, col);
        }
}

/* A grid line and a label at every decade of both log axes (cost across, error up). */
static void decade_grid(canvas *cv, double lc0, double lc1, double le0, double le1)
{
    const unsigned char ink[3] = {30, 30, 30}, grid[3] = {225, 225, 225};
    int pw = W - LEFT - RIGHT, ph = H - TOP - BOTTOM;
    char label[64];
    for (double d = lc0; d <= lc1 + 1e-9; d++) {
        int x = LEFT + (int)lround((d - lc0) / (lc1 - lc0) * pw);
        line(cv, x, TOP, x, TOP + ph, grid, 1);
        snprintf(label, sizeof label, "%g", pow(10, d));
        text(cv, x - 3 * (int)strlen(label) * 2, TOP + ph + 8, label, ink, 2);
    }
    for (double d = le0; d <= le1 + 1e-9; d++) {
        int y = TOP + ph - (int)lround((d - le0) / (le1 - le0) * ph);
        line(cv, LEFT, y, LEFT + pw, y, grid, 1);
        snprintf(label, sizeof label, "%g", pow(10, d));
        text(cv, LEFT - 12 * (int)strlen(label) - 6, y - 7, label, ink, 2);
    }
}

int bench_plot_write(const char *path, char names[][64], int backends,
                     bench_plot_point pts[][LAVA_QUALITY_COUNT], char *err, size_t err_size)
{
    const unsigned char ink[3] = {30, 30, 30};
    double c0 = INFINITY, c1 = 0, e0 = INFINITY, e1 = 0;
    for (int b = 0; b < backends; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            if (pts[b][q].cost > 0) {
                c0 = fmin(c0, pts[b][q].cost);
                c1 = fmax(c1, pts[b][q].cost);
            }
            if (pts[b][q].error > 0) {
                e0 = fmin(e0, pts[b][q].error);
                e1 = fmax(e1, pts[b][q].error);
            }
            if (pts[b][q].lo > 0)
                e0 = fmin(e0, pts[b][q].lo);
            if (pts[b][q].hi > 0)
                e1 = fmax(e1, pts[b][q].hi);
        }
    if (!(c1 > 0))
        c0 = 1, c1 = 10;
    if (!(e1 > 0))
        e0 = 0.01, e1 = 1;
    /* Whole decades around the data, the error axis down to 1e-3 at least. */
    double lc0 = floor(log10(c0)), lc1 = ceil(log10(c1) + 1e-9);
    double le0 = fmin(floor(log10(e0)), -3), le1 = fmax(ceil(log10(e1) + 1e-9), 0);
    canvas cv;
    if (canvas_open(&cv, path, err, err_size) != 0)
        return -1;
    int pw = W - LEFT - RIGHT, ph = H - TOP - BOTTOM;
#define PX(cost) (LEFT + (int)lround((log10(cost) - lc0) / (lc1 - lc0) * pw))
#define PY(e) (TOP + ph - (int)lround((log10(e) - le0) / (le1 - le0) * ph))
    char label[64];
    decade_grid(&cv, lc0, lc1, le0, le1);
    /* The goal for the default: within 10% of ultra, dashed. */
    const unsigned char goal[3] = {150, 150, 150};
    for (int x = LEFT; x < LEFT + pw; x += 12)
        line(&cv, x, PY(0.1), x + 6, PY(0.1), goal, 1);
    text(&cv, LEFT + 6, PY(0.1) - 18, "10% GOAL", goal, 2);
    line(&cv, LEFT, TOP + ph, LEFT + pw, TOP + ph, ink, 1);
    line(&cv, LEFT, TOP, LEFT, TOP + ph, ink, 1);
    text(&cv, LEFT, TOP + ph + 34, "COST: CPU MS PER SIMULATED SECOND (PHYSICS + SURFACE AT 30 FPS)",
         ink, 2);
    text(&cv, LEFT, 12, "LONG-RUN ERROR AGAINST ULTRA, 90% INTERVALS; U ON THE BOTTOM EDGE", ink,
         2);

    for (int b = 0; b < backends; b++) {
        const unsigned char *col = palette[b % (int)(sizeof palette / sizeof palette[0])];
        int px = -1, py = -1;
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            if (!(pts[b][q].cost > 0))
                continue;
            double e = pts[b][q].error > 0 ? pts[b][q].error : pow(10, le0);
            int x = PX(pts[b][q].cost), y = PY(e);
            if (px >= 0)
                line(&cv, px, py, x, y, col, 3);
            px = x;
            py = y;
        }
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            if (!(pts[b][q].cost > 0))
                continue;
            double e = pts[b][q].error > 0 ? pts[b][q].error : pow(10, le0);
            int x = PX(pts[b][q].cost), y = PY(e);
            if (pts[b][q].hi > 0)
                bar(&cv, x, PY(fmax(pts[b][q].lo, pow(10, le0))), PY(pts[b][q].hi), col);
            marker(&cv, x, y, 6, col, 1);
            if (q == (int)bench_default_level(names[b]))
                marker(&cv, x, y, 11, ink, 0);
            char l[2] = {"LMHU"[q], 0};
            text(&cv, x + 8, y - 18, l, col, 2);
        }
        snprintf(label, sizeof label, "%s", names[b]);
        marker(&cv, LEFT + pw - 250, TOP + 20 + 24 * b, 6, col, 1);
        text(&cv, LEFT + pw - 236, TOP + 13 + 24 * b, label, ink, 2);
    }
    text(&cv, LEFT + pw - 250, TOP + 13 + 24 * backends, "O = DEFAULT", ink, 2);
    text(&cv, LEFT + pw - 250, TOP + 13 + 24 * (backends + 1), "L M H U = LOW..ULTRA", ink, 2);
#undef PX
#undef PY
    return canvas_close(&cv, path, err, err_size);
}

/* A point of a knob's polyline: the value over the default's, the error and its interval. */
typedef struct knob_point {
    double f, e, lo, hi;
} knob_point;

int bench_plot_knobs(const char *path, char names[][64], int backends,
                     const bench_series_point series[][BENCH_SERIES_MAX],
                     const bench_accuracy *defaults, char *err, size_t err_size)
{
    const unsigned char ink[3] = {30, 30, 30}, grid[3] = {225, 225, 225};
    /* Linear error axis from 0 (a level can be near ultra), log2 knob axis 1/4 to 4. */
    double e1 = 0.1;
    for (int b = 0; b < backends; b++) {
        e1 = fmax(e1, defaults[b].err_hi > 0 ? defaults[b].err_hi : 0);
        for (int i = 0; i < BENCH_SERIES_MAX; i++)
            if (series[b][i].knob[0] && series[b][i].acc.done)
                e1 = fmax(e1, fmax(series[b][i].acc.err_hi, series[b][i].acc.err_longrun));
    }
    e1 = ceil(fmin(e1, 2.0) * 10 + 1e-9) / 10;
    canvas cv;
    if (canvas_open(&cv, path, err, err_size) != 0)
        return -1;
    int pw = W - LEFT - RIGHT, ph = H - TOP - BOTTOM;
#define PX(f) (LEFT + (int)lround((log2(f) + 2) / 4 * pw))
#define PY(e) (TOP + ph - (int)lround(fmin(e, e1) / e1 * ph))
    char label[64];
    for (int d = -2; d <= 2; d++) {
        int x = PX(pow(2, d));
        line(&cv, x, TOP, x, TOP + ph, grid, 1);
        snprintf(label, sizeof label, d < 0 ? "1/%g" : "%g", pow(2, abs(d)));
        text(&cv, x - 6 * (int)strlen(label), TOP + ph + 8, label, ink, 2);
    }
    double tick = e1 > 0.6 ? 0.2 : e1 > 0.3 ? 0.1 : 0.05;
    for (double e = 0; e <= e1 + 1e-9; e += tick) {
        int y = PY(e);
        line(&cv, LEFT, y, LEFT + pw, y, grid, 1);
        snprintf(label, sizeof label, "%.0f%%", 100 * e);
        text(&cv, LEFT - 12 * (int)strlen(label) - 6, y - 7, label, ink, 2);
    }
    const unsigned char goal[3] = {150, 150, 150};
    for (int x = LEFT; x < LEFT + pw; x += 12)
        line(&cv, x, PY(0.1), x + 6, PY(0.1), goal, 1);
    line(&cv, LEFT, TOP + ph, LEFT + pw, TOP + ph, ink, 1);
    line(&cv, LEFT, TOP, LEFT, TOP + ph, ink, 1);
    text(&cv, LEFT, TOP + ph + 34, "KNOB VALUE / DEFAULT LEVEL'S (STEP KNOBS: FINER TO THE RIGHT)",
         ink, 2);
    text(&cv, LEFT, 12, "LONG-RUN ERROR AGAINST ULTRA, 90% INTERVALS, ONE KNOB CHANGED", ink, 2);
    int legend = 0;
    for (int b = 0; b < backends; b++) {
        const unsigned char *col = palette[b % (int)(sizeof palette / sizeof palette[0])];
        const bench_accuracy *d = &defaults[b];
        if (!d->done)
            continue;
        /* One polyline per knob, through the default's own point at 1. */
        const char *knobs[BENCH_SERIES_MAX];
        int nk = 0;
        for (int i = 0; i < BENCH_SERIES_MAX; i++) {
            const char *k = series[b][i].knob;
            int seen = !k[0];
            for (int m = 0; m < nk && !seen; m++)
                seen = strcmp(knobs[m], k) == 0;
            if (!seen)
                knobs[nk++] = k;
        }
        for (int m = 0; m < nk; m++) {
            /* The default's own point at 1, then the knob's runs, in order of the value. */
            knob_point pt[BENCH_SERIES_MAX + 1];
            int np = 0;
            pt[np++] = (knob_point){1, d->err_longrun, d->err_lo, d->err_hi};
            for (int i = 0; i < BENCH_SERIES_MAX; i++) {
                const bench_series_point *sp = &series[b][i];
                if (strcmp(sp->knob, knobs[m]) || !sp->acc.done || !(sp->base > 0))
                    continue;
                pt[np] = (knob_point){sp->value / sp->base, sp->acc.err_longrun,
                                         sp->acc.err_lo, sp->acc.err_hi};
                for (int k = np++; k > 0 && pt[k].f < pt[k - 1].f; k--) {
                    knob_point t = pt[k];
                    pt[k] = pt[k - 1];
                    pt[k - 1] = t;
                }
            }
            /* Knobs of one backend side by side, a few pixels apart, so the bars show. */
            int shift = 6 * m - 3 * (nk - 1);
            for (int i = 0; i < np; i++) {
                int x = PX(pt[i].f) + shift, y = PY(pt[i].e);
                if (i)
                    line(&cv, PX(pt[i - 1].f) + shift, PY(pt[i - 1].e), x, y, col, m ? 1 : 3);
                if (pt[i].hi > 0)
                    bar(&cv, x, PY(fmax(pt[i].lo, 0)), PY(pt[i].hi), col);
                marker(&cv, x, y, 5, col, m == 0);
            }
            snprintf(label, sizeof label, "%s %s", names[b], knobs[m]);
            marker(&cv, LEFT + pw - 330, TOP + 20 + 24 * legend, 5, col, m == 0);
            text(&cv, LEFT + pw - 316, TOP + 13 + 24 * legend, label, ink, 2);
            legend++;
        }
    }
    text(&cv, LEFT + pw - 330, TOP + 13 + 24 * legend, "AT 1: THE DEFAULT LEVEL", ink, 2);
#undef PX
#undef PY
    return canvas_close(&cv, path, err, err_size);
}

int bench_plot_reference(const char *path, char labels[][64], const bench_plot_point *pts,
                         int count, char *err, size_t err_size)
{
    const unsigned char ink[3] = {30, 30, 30};
    double c0 = INFINITY, c1 = 0, e0 = INFINITY, e1 = 0;
    for (int i = 0; i < count; i++) {
        if (pts[i].cost > 0) {
            c0 = fmin(c0, pts[i].cost);
            c1 = fmax(c1, pts[i].cost);
        }
        if (pts[i].error > 0) {
            e0 = fmin(e0, pts[i].error);
            e1 = fmax(e1, pts[i].error);
        }
    }
    if (!(c1 > 0))
        c0 = 1, c1 = 10;
    if (!(e1 > 0))
        e0 = 0.01, e1 = 1;
    double lc0 = floor(log10(c0)), lc1 = ceil(log10(c1) + 1e-9);
    double le0 = floor(log10(e0)), le1 = fmax(ceil(log10(e1) + 1e-9), le0 + 1);
    canvas cv;
    if (canvas_open(&cv, path, err, err_size) != 0)
        return -1;
    int pw = W - LEFT - RIGHT, ph = H - TOP - BOTTOM;
#define PX(cost) (LEFT + (int)lround((log10(cost) - lc0) / (lc1 - lc0) * pw))
#define PY(e) (TOP + ph - (int)lround((log10(e) - le0) / (le1 - le0) * ph))
    decade_grid(&cv, lc0, lc1, le0, le1);
    line(&cv, LEFT, TOP + ph, LEFT + pw, TOP + ph, ink, 1);
    line(&cv, LEFT, TOP, LEFT, TOP + ph, ink, 1);
    text(&cv, LEFT, TOP + ph + 34, "COST: CPU MS A FRAME (ONE THREAD FOR THE RAY TRACER)", ink,
         2);
    text(&cv, LEFT, 12, "MEAN DELTA E*AB FROM THE RAY-TRACED IMAGE, OVER THE LAMP", ink, 2);
    for (int i = 0; i < count; i++) {
        if (!(pts[i].cost > 0) || !(pts[i].error > 0))
            continue;
        const unsigned char *col = palette[i % (int)(sizeof palette / sizeof palette[0])];
        int x = PX(pts[i].cost), y = PY(pts[i].error);
        marker(&cv, x, y, 6, col, 1);
        /* Labels step down a line each so that points close together stay readable, and
           sit left of a point near the right edge. */
        int width = 12 * (int)strlen(labels[i]);
        int lx = x + width + 8 > W - 4 ? x - width - 8 : x + 8;
        text(&cv, lx, y - 18 + 18 * (i % 3), labels[i], col, 2);
    }
#undef PX
#undef PY
    return canvas_close(&cv, path, err, err_size);
}
