/* How far the wax's outline on screen jumps from one 30 fps frame to the next at 600x900
   (its triangles projected with the view's camera, rasterized into a coverage mask) where a
   blob splits, merges or joins or leaves the pool, beyond what the wax's own motion moves
   it. The goal is JUMP_LIMIT; the surface does not meet it yet (a neck under the wide
   support goes in one frame, and a blob's level still changes at some events), so the
   asserts hold today's figures as a floor that may not get worse (the JUMP_FLOOR_* below)
   and every figure is printed. The jump between frames A and B
   is the Hausdorff distance between their outlines: the farthest any outline pixel of either
   lies from the other's outline, read from an exact Euclidean distance map (Felzenszwalb and
   Huttenlocher's two passes of lower envelopes of parabolas). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "lavalamp/prng.h"
#include "session.h"
#include "stepper.h"
#include "surface.h"

#define WIDTH 600
#define HEIGHT 900
#define RATE 30.0
#define JUMP_LIMIT 2.0 /* px: the goal */
/* Today's figures, a little above what they measure (the built pinch-off: split 9.5 px,
   merge 6.7 px; the default lamp: 21 of 89 event frames more than JUMP_LIMIT beyond the motion
   around them, 23.6%; 12 of 67 with surface_tension 0, whose first minute splits less
   often). A change that makes them worse fails; one that betters them
   lowers these. */
#define JUMP_FLOOR_PINCH 11.0     /* px */
#define JUMP_FLOOR_SHARE 0.25     /* share of event frames over JUMP_LIMIT beyond their motion */
/* A distance map covers its outline's bounding box and this many pixels around it: jumps
   farther than that are reported as this (already far past the limit). */
#define MARGIN 32
/* Frames after an event that its blend still shapes: blend_time (0.4 s) and the frame that
   drops the bridge. */
#define BLEND_FRAMES ((int)(0.4 * RATE) + 2)

/* ---- Outlines ------------------------------------------------------------------------------ */

typedef struct outline {
    uint8_t *mask;        /* WIDTH x HEIGHT, 1 where a wax triangle covers the pixel's centre */
    uint32_t *pixels;     /* outline pixels (y * WIDTH + x): wax with a 4-neighbour that is not */
    uint32_t count;
    int x0, y0, x1, y1;   /* the distance map's rectangle, half-open */
    float *dist2;         /* squared distance (px^2) to the nearest outline pixel, row-major */
    float *px, *py;       /* projected vertices */
    uint32_t vertex_cap;
} outline;

static void outline_init(outline *o)
{
    memset(o, 0, sizeof *o);
    o->mask = malloc((size_t)WIDTH * HEIGHT);
    o->pixels = malloc((size_t)WIDTH * HEIGHT * sizeof *o->pixels);
    o->dist2 = malloc((size_t)WIDTH * HEIGHT * sizeof *o->dist2);
    assert_non_null(o->mask);
    assert_non_null(o->pixels);
    assert_non_null(o->dist2);
}

static void outline_free(outline *o)
{
    free(o->mask);
    free(o->pixels);
    free(o->dist2);
    free(o->px);
    free(o->py);
}

static void swap_outlines(outline *a, outline *b)
{
    outline t = *a;
    *a = *b;
    *b = t;
}

/* Marks the pixels whose centres lie in the triangle (either winding; edges included, so
   triangles sharing an edge leave no crack). */
static void fill_triangle(uint8_t *mask, float ax, float ay, float bx, float by, float cx,
                          float cy)
{
    double area = ((double)bx - ax) * ((double)cy - ay) - ((double)cx - ax) * ((double)by - ay);
    if (area == 0.0 || !isfinite(area))
        return;
    if (area < 0.0) {
        float tx = bx, ty = by;
        bx = cx;
        by = cy;
        cx = tx;
        cy = ty;
    }
    int i0 = (int)ceil(fmin(ax, fmin(bx, cx)) - 0.5), i1 = (int)floor(fmax(ax, fmax(bx, cx)) - 0.5);
    int j0 = (int)ceil(fmin(ay, fmin(by, cy)) - 0.5), j1 = (int)floor(fmax(ay, fmax(by, cy)) - 0.5);
    i0 = i0 < 0 ? 0 : i0;
    j0 = j0 < 0 ? 0 : j0;
    i1 = i1 >= WIDTH ? WIDTH - 1 : i1;
    j1 = j1 >= HEIGHT ? HEIGHT - 1 : j1;
    for (int j = j0; j <= j1; j++) {
        double y = j + 0.5;
        for (int i = i0; i <= i1; i++) {
            double x = i + 0.5;
            if (((double)bx - ax) * (y - ay) - ((double)by - ay) * (x - ax) >= 0.0 &&
                ((double)cx - bx) * (y - by) - ((double)cy - by) * (x - bx) >= 0.0 &&
                ((double)ax - cx) * (y - cy) - ((double)ay - cy) * (x - cx) >= 0.0)
                mask[(size_t)j * WIDTH + i] = 1;
        }
    }
}

/* No outline pixel: larger than any squared distance in the image. */
#define FAR 1e20

/* One dimension of the exact distance transform, d[q] = min_p (q - p)^2 + f[p]: the lower
   envelope of the parabolas of the finite f[p] (v: their feet, z: where each takes over). */
static void distance_1d(const double *f, int n, double *d, int *v, double *z)
{
    int k = -1;
    for (int q = 0; q < n; q++) {
        if (f[q] >= FAR)
            continue;
        double s = -INFINITY;
        while (k >= 0) {
            int p = v[k];
            s = ((f[q] + (double)q * q) - (f[p] + (double)p * p)) / (2.0 * (q - p));
            if (s > z[k])
                break;
            k--;
        }
        if (k < 0)
            s = -INFINITY;
        k++;
        v[k] = q;
        z[k] = s;
        z[k + 1] = INFINITY;
    }
    if (k < 0) {
        for (int q = 0; q < n; q++)
            d[q] = FAR;
        return;
    }
    k = 0;
    for (int q = 0; q < n; q++) {
        while (z[k + 1] < q)
            k++;
        d[q] = (double)(q - v[k]) * (q - v[k]) + f[v[k]];
    }
}

/* The squared distance map of o's outline over its rectangle. */
static void outline_distance_map(outline *o)
{
    enum { LONG = (WIDTH > HEIGHT ? WIDTH : HEIGHT) + 1 };
    static double f[LONG], d[LONG], z[LONG + 1];
    static int v[LONG];
    int w = o->x1 - o->x0, h = o->y1 - o->y0;
    for (int i = 0; i < w * h; i++)
        o->dist2[i] = (float)FAR;
    for (uint32_t k = 0; k < o->count; k++) {
        int x = (int)(o->pixels[k] % WIDTH) - o->x0, y = (int)(o->pixels[k] / WIDTH) - o->y0;
        o->dist2[y * w + x] = 0.0f;
    }
    for (int x = 0; x < w; x++) {
        for (int y = 0; y < h; y++)
            f[y] = o->dist2[y * w + x] >= (float)FAR ? FAR : o->dist2[y * w + x];
        distance_1d(f, h, d, v, z);
        for (int y = 0; y < h; y++)
            o->dist2[y * w + x] = (float)d[y];
    }
    for (int y = 0; y < h; y++) {
        for (int x = 0; x < w; x++)
            f[x] = o->dist2[y * w + x] >= (float)FAR ? FAR : o->dist2[y * w + x];
        distance_1d(f, w, d, v, z);
        for (int x = 0; x < w; x++)
            o->dist2[y * w + x] = (float)d[x];
    }
}

/* The outline of the wax o->mask holds, and its distance map. */
static void outline_from_mask(outline *o)
{
    o->count = 0;
    int x0 = WIDTH, y0 = HEIGHT, x1 = -1, y1 = -1;
    for (int y = 0; y < HEIGHT; y++)
        for (int x = 0; x < WIDTH; x++) {
            const uint8_t *m = &o->mask[(size_t)y * WIDTH + x];
            if (!*m)
                continue;
            int edge = x == 0 || x == WIDTH - 1 || y == 0 || y == HEIGHT - 1 || !m[-1] ||
                       !m[1] || !m[-WIDTH] || !m[WIDTH];
            if (!edge)
                continue;
            o->pixels[o->count++] = (uint32_t)(y * WIDTH + x);
            x0 = x < x0 ? x : x0;
            x1 = x > x1 ? x : x1;
            y0 = y < y0 ? y : y0;
            y1 = y > y1 ? y : y1;
        }
    o->x0 = x0 - MARGIN < 0 ? 0 : x0 - MARGIN;
    o->y0 = y0 - MARGIN < 0 ? 0 : y0 - MARGIN;
    o->x1 = x1 + 1 + MARGIN > WIDTH ? WIDTH : x1 + 1 + MARGIN;
    o->y1 = y1 + 1 + MARGIN > HEIGHT ? HEIGHT : y1 + 1 + MARGIN;
    if (o->count == 0)
        o->x0 = o->y0 = o->x1 = o->y1 = 0;
    outline_distance_map(o);
}

/* The outline of the wax triangles of `wax` from index `first` on, seen by cam (the core's
   projection, as the renderer's view and projection matrices place them), and its distance
   map. */
static void outline_of_wax(outline *o, const lava_geometry *wax, uint32_t first,
                           const lava_camera *cam)
{
    if (wax->vertex_count > o->vertex_cap) {
        o->vertex_cap = wax->vertex_count;
        free(o->px);
        free(o->py);
        o->px = malloc((size_t)o->vertex_cap * sizeof *o->px);
        o->py = malloc((size_t)o->vertex_cap * sizeof *o->py);
        assert_non_null(o->px);
        assert_non_null(o->py);
    }
    for (uint32_t i = 0; i < wax->vertex_count; i++)
        if (lava_camera_project(cam, wax->vertices[i].position, WIDTH, HEIGHT, &o->px[i],
                                &o->py[i]) != 0)
            o->px[i] = NAN; /* behind the eye: its triangles are left out */
    memset(o->mask, 0, (size_t)WIDTH * HEIGHT);
    for (uint32_t t = first; t + 2 < wax->index_count; t += 3) {
        uint32_t a = wax->indices[t], b = wax->indices[t + 1], c = wax->indices[t + 2];
        if (isnan(o->px[a]) || isnan(o->px[b]) || isnan(o->px[c]))
            continue;
        fill_triangle(o->mask, o->px[a], o->py[a], o->px[b], o->py[b], o->px[c], o->py[c]);
    }
    outline_from_mask(o);
}

/* The farthest (px) an outline pixel of `from` lies from the outline of `to` (at most MARGIN),
   and that pixel. */
static double outline_distance(const outline *from, const outline *to, uint32_t *where)
{
    double worst = 0.0;
    int w = to->x1 - to->x0;
    for (uint32_t k = 0; k < from->count; k++) {
        int x = (int)(from->pixels[k] % WIDTH), y = (int)(from->pixels[k] / WIDTH);
        double d = MARGIN;
        if (to->count > 0 && x >= to->x0 && x < to->x1 && y >= to->y0 && y < to->y1)
            d = fmin(MARGIN, sqrt(to->dist2[(y - to->y0) * w + (x - to->x0)]));
        if (d > worst) {
            worst = d;
            *where = from->pixels[k];
        }
    }
    return worst;
}

/* How far the outline jumped from a to b (px), and where (a pixel of either outline). */
static double outline_jump(const outline *a, const outline *b, uint32_t *where)
{
    uint32_t wa = 0, wb = 0;
    double ab = outline_distance(a, b, &wa), ba = outline_distance(b, a, &wb);
    *where = ab >= ba ? wa : wb;
    return fmax(ab, ba);
}

/* Fills o->mask with an ellipse of semi-axes rx, ry (px) centred at (cx, cy), and a disc of
   radius r at (dx, dy) when r > 0. */
static void fill_shapes(outline *o, double cx, double cy, double rx, double ry, double dx,
                        double dy, double r)
{
    for (int y = 0; y < HEIGHT; y++)
        for (int x = 0; x < WIDTH; x++) {
            double u = (x + 0.5 - cx) / rx, v = (y + 0.5 - cy) / ry;
            double e = x + 0.5 - dx, f = y + 0.5 - dy;
            o->mask[(size_t)y * WIDTH + x] = u * u + v * v <= 1.0 || e * e + f * f <= r * r;
        }
    outline_from_mask(o);
}

/* The jump between two outlines by brute force: every pair of their pixels. */
static double brute_jump(const outline *a, const outline *b)
{
    double worst = 0.0;
    for (int pass = 0; pass < 2; pass++) {
        const outline *from = pass ? b : a, *to = pass ? a : b;
        for (uint32_t i = 0; i < from->count; i++) {
            double best = INFINITY;
            for (uint32_t j = 0; j < to->count; j++) {
                double dx = (double)(from->pixels[i] % WIDTH) - (double)(to->pixels[j] % WIDTH);
                double dy = (double)(from->pixels[i] / WIDTH) - (double)(to->pixels[j] / WIDTH);
                best = fmin(best, dx * dx + dy * dy);
            }
            worst = fmax(worst, sqrt(best));
        }
    }
    return worst;
}

/* The measure itself: an outline moved by 3 px jumps 3 px, a drop that appears 12 px from the
   wax jumps as far as its far side, and the distance map agrees with brute force. */
static void test_jump_is_how_far_the_outline_moved(void **state)
{
    (void)state;
    outline a, b;
    outline_init(&a);
    outline_init(&b);
    uint32_t where;
    fill_shapes(&a, 300.0, 450.0, 40.0, 60.0, 0.0, 0.0, 0.0);
    fill_shapes(&b, 303.0, 450.0, 40.0, 60.0, 0.0, 0.0, 0.0);
    assert_true(fabs(outline_jump(&a, &b, &where) - 3.0) < 1e-6);
    assert_true(fabs(outline_jump(&a, &a, &where)) < 1e-6);
    /* A drop of radius 5 whose near side is 12 px right of the wax: its far side is 22 px
       from the wax's outline. */
    fill_shapes(&b, 300.0, 450.0, 40.0, 60.0, 357.0, 450.0, 5.0);
    double drop = outline_jump(&a, &b, &where);
    assert_true(drop > 20.0 && drop < 23.0);
    assert_true(where % WIDTH > 355);
    /* Shapes apart by more than MARGIN count as MARGIN. */
    fill_shapes(&b, 300.0, 450.0, 40.0, 60.0, 300.0, 600.0, 10.0);
    assert_true(fabs(outline_jump(&a, &b, &where) - MARGIN) < 1e-6);
    /* The distance map is exact: a squashed, shifted ellipse against the first. */
    fill_shapes(&b, 305.5, 447.0, 31.0, 66.0, 0.0, 0.0, 0.0);
    assert_true(fabs(outline_jump(&a, &b, &where) - brute_jump(&a, &b)) < 1e-4);
    outline_free(&a);
    outline_free(&b);
}

/* ---- The lamp's view ----------------------------------------------------------------------- */

static void open_default_lamp(lava_session *s, lava_camera *cam, lava_demand *d)
{
    lava_session_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.quality = LAVA_QUALITY_BACKEND_DEFAULT;
    cfg.seed = 1;
    char err[4096];
    if (lava_session_open(s, &cfg, "astro", "particles", err, sizeof err) != 0)
        fail_msg("%s", err);
    lava_session_camera(s, WIDTH, HEIGHT, cam);
    lava_session_view_demand(s, cam, WIDTH, HEIGHT, RATE, d);
    d->wants = LAVA_WANT_SURFACE;
}

static void step_one_frame(lava_session *s)
{
    for (int i = 0; i < (int)lround(1.0 / RATE / LAVA_PHYSICS_STEP); i++)
        lava_session_step(s, LAVA_PHYSICS_STEP);
}

/* ---- 1. A built pinch-off ------------------------------------------------------------------ */

/* The particles backend's default lamp: spacing h, each particle reported as a ball of support
   2.2 h (backends/particles/sim.h); a blob splits where no chain of particles closer than 1.3
   bond lengths (about 1.12 h each) joins it, and two blobs merge where particles of theirs
   touch (two particle radii of 0.62 h). */
#define SPACING 0.53
#define SUPPORT (2.2 * SPACING)
#define SPLIT_DISTANCE (1.3 * 1.12 * SPACING)
#define CONTACT_DISTANCE (2.0 * 0.6204 * SPACING)
#define HALF_RADIUS 2.0   /* cm, each half of the pinch */
#define NECK_RADIUS 0.8   /* cm */
#define APART_SPEED 2.0   /* cm/s, the halves' speed away from each other */
#define PINCH_Y 14.0      /* cm, the middle of astro's glass */
#define PINCH_FRAMES 60
#define PINCH_REST 15     /* frames at rest before the halves start moving apart */

typedef struct pinch {
    lava_ball *rest;      /* at rest, y relative to the cut between the halves */
    lava_ball *now;
    uint32_t n, upper;    /* balls; those above the cut come first */
} pinch;

/* Two spheres of wax, one above the other, joined by a neck: particles on a face-centred cubic
   lattice (as relaxed wax packs) at number density 1 / h^3, each nudged by up to 0.1 h. The
   lattice's layers straddle the cut y = 0, so each half starts packed against the other. */
static void pinch_build(pinch *p)
{
    const double a = cbrt(4.0) * SPACING; /* the cube of an fcc cell holds 4 particles */
    static const double basis[4][3] = {{0, 0, 0}, {0.5, 0.5, 0}, {0.5, 0, 0.5}, {0, 0.5, 0.5}};
    const double centre = HALF_RADIUS + 0.2; /* each sphere's centre from the cut */
    enum { MAX = 4096 };
    p->rest = malloc(MAX * sizeof *p->rest);
    p->now = malloc(MAX * sizeof *p->now);
    assert_non_null(p->rest);
    assert_non_null(p->now);
    lava_prng rng;
    lava_prng_seed(&rng, 11);
    lava_ball *below = malloc(MAX * sizeof *below);
    assert_non_null(below);
    uint32_t n_below = 0;
    p->n = 0;
    int span = (int)((centre + HALF_RADIUS) / a) + 2;
    for (int i = -span; i <= span; i++)
        for (int j = -span; j <= span; j++)
            for (int k = -span; k <= span; k++)
                for (int b = 0; b < 4; b++) {
                    double q[3] = {(i + basis[b][0]) * a, (j + basis[b][1]) * a + 0.25 * a,
                                   (k + basis[b][2]) * a};
                    double ys = fabs(q[1]) - centre, r2 = q[0] * q[0] + q[2] * q[2];
                    int in_sphere = r2 + ys * ys <= HALF_RADIUS * HALF_RADIUS;
                    int in_neck = r2 <= NECK_RADIUS * NECK_RADIUS && fabs(q[1]) <= centre;
                    if (!in_sphere && !in_neck)
                        continue;
                    for (int c = 0; c < 3; c++)
                        q[c] += 0.1 * SPACING * (2.0 * lava_prng_uniform(&rng) - 1.0);
                    lava_ball ball = {(float)q[0], (float)q[1], (float)q[2], (float)SUPPORT,
                                      0.8f};
                    if (q[1] > 0.0 && p->n < MAX)
                        p->rest[p->n++] = ball;
                    else if (q[1] <= 0.0 && n_below < MAX)
                        below[n_below++] = ball;
                }
    p->upper = p->n;
    assert_true(p->n + n_below <= MAX);
    memcpy(p->rest + p->n, below, n_below * sizeof *below);
    p->n += n_below;
    free(below);
}

/* The balls when the halves have moved `apart` cm away from each other; returns the closest
   any ball above the cut comes to one below it. */
static double pinch_pose(pinch *p, double apart)
{
    for (uint32_t i = 0; i < p->n; i++) {
        p->now[i] = p->rest[i];
        p->now[i].y += (float)(PINCH_Y + (i < p->upper ? 0.5 : -0.5) * apart);
    }
    double closest = INFINITY;
    for (uint32_t i = 0; i < p->upper; i++)
        for (uint32_t j = p->upper; j < p->n; j++) {
            double dx = p->now[i].x - p->now[j].x, dy = p->now[i].y - p->now[j].y,
                   dz = p->now[i].z - p->now[j].z;
            closest = fmin(closest, dx * dx + dy * dy + dz * dz);
        }
    return sqrt(closest);
}

/* How far apart the halves are at frame f of the split: at rest, then moving apart. */
static double pinch_apart(int f)
{
    return f <= PINCH_REST ? 0.0 : APART_SPEED * (f - PINCH_REST) / RATE;
}

typedef struct jumps {
    double event, motion;   /* the largest jump over the event's blend, and elsewhere */
    int event_frame;        /* where the event's largest jump was */
} jumps;

/* Surfaces the pinch frame by frame with the session's options, its halves one blob or two
   (ids 7 and 8) as the backend would report them; `merging` runs the split backwards in
   pose (time still runs forwards). The event is the first frame whose grouping differs from
   the one before. */
static jumps pinch_run(pinch *p, const lava_surface_options *session_options,
                       const lava_camera *cam, int merging)
{
    lava_surface *surface = lava_surface_create();
    assert_non_null(surface);
    lava_geometry wax;
    memset(&wax, 0, sizeof wax);
    outline last, now;
    outline_init(&last);
    outline_init(&now);
    lava_surface_options so = *session_options;
    so.append = 0;
    double jump[PINCH_FRAMES];
    int event = -1, was_split = -1;
    for (int f = 0; f < PINCH_FRAMES; f++) {
        double closest = pinch_pose(p, pinch_apart(merging ? PINCH_FRAMES - 1 - f : f));
        int split = merging ? closest >= CONTACT_DISTANCE : closest > SPLIT_DISTANCE;
        lava_metaball_group groups[2] = {{p->now, p->n, 7}, {0}};
        uint32_t count = 1;
        if (split) {
            groups[0].ball_count = p->upper;
            groups[1] = (lava_metaball_group){p->now + p->upper, p->n - p->upper, 8};
            count = 2;
        }
        if (was_split >= 0 && split != was_split && event < 0)
            event = f;
        was_split = split;
        so.time = f / RATE;
        lava_surface_report rep;
        assert_int_equal(lava_surface_build(surface, groups, count, &so, &wax, &rep), 0);
        outline_of_wax(&now, &wax, 0, cam);
        assert_true(now.count > 0);
        uint32_t where = 0;
        jump[f] = f > 0 ? outline_jump(&last, &now, &where) : 0.0;
        swap_outlines(&last, &now);
    }
    assert_true(event > 0); /* the halves did become two blobs (or one) */
    jumps r = {0.0, 0.0, event};
    for (int f = 1; f < PINCH_FRAMES; f++) {
        int in_blend = f >= event && f < event + BLEND_FRAMES;
        if (in_blend && jump[f] > r.event) {
            r.event = jump[f];
            r.event_frame = f;
        }
        if (!in_blend)
            r.motion = fmax(r.motion, jump[f]);
    }
    char line[4 * PINCH_FRAMES + 1] = "";
    for (int f = event - 2; f < event + BLEND_FRAMES + 2 && f < PINCH_FRAMES; f++)
        snprintf(line + strlen(line), sizeof line - strlen(line), " %.1f", jump[f]);
    print_message("%s at frame %d: jumps from frame %d on:%s px\n", merging ? "merge" : "split",
                  event, event - 2, line);
    outline_free(&last);
    outline_free(&now);
    lava_geometry_free(&wax);
    lava_surface_destroy(surface);
    return r;
}

/* A blob pulled in two at 2 cm/s, and two that meet at that speed: the blend grows or
   pinches the neck over 0.4 s; from the event's frame to the blend's end no frame may move
   the outline more than JUMP_FLOOR_PINCH (the goal: JUMP_LIMIT). */
static void test_pinch_off_and_merge_jumps_no_worse(void **state)
{
    (void)state;
    lava_session s;
    lava_camera cam;
    lava_demand d;
    open_default_lamp(&s, &cam, &d);
    /* The session's own options for this view (cell, level, blend, wide support, wax per
       ball), taken from one of its frames. */
    step_one_frame(&s);
    lava_session_make_view_frame(&s, &cam, NULL, WIDTH, HEIGHT, RATE, &d, 1.0);
    lava_surface *scratch = lava_surface_create();
    lava_geometry g;
    memset(&g, 0, sizeof g);
    lava_surface_options so;
    lava_surface_report rep;
    lava_session_wax_into(&s, scratch, &d, 1.0, 1, &g, &so, &rep);
    assert_true(so.blend_time > 0.0 && so.ball_volume > 0.0);
    lava_geometry_free(&g);
    lava_surface_destroy(scratch);
    float top[3] = {0.0f, (float)PINCH_Y, 0.0f}, under[3] = {0.0f, (float)PINCH_Y - 1.0f, 0.0f};
    float y_top, y_under, x;
    lava_camera_project(&cam, top, WIDTH, HEIGHT, &x, &y_top);
    lava_camera_project(&cam, under, WIDTH, HEIGHT, &x, &y_under);

    pinch p;
    pinch_build(&p);
    jumps split = pinch_run(&p, &so, &cam, 0);
    jumps merge = pinch_run(&p, &so, &cam, 1);
    print_message("pinch of %u balls at %.1f px/cm, cell %.2f cm: split jumps %.2f px (frame "
                  "%d), merge %.2f px (frame %d); motion alone %.2f and %.2f px\n", p.n,
                  y_under - y_top, so.cell_size, split.event, split.event_frame, merge.event,
                  merge.event_frame, split.motion, merge.motion);
    /* The halves move half a pixel a frame: apart from the event the outline moves at most
       a pixel (rasterization), so the bar is absolute here. */
    assert_true(split.motion < JUMP_LIMIT && merge.motion < JUMP_LIMIT);
    assert_true(split.event <= JUMP_FLOOR_PINCH);
    assert_true(merge.event <= JUMP_FLOOR_PINCH);
    free(p.rest);
    free(p.now);
    lava_session_close(&s);
}

/* ---- 2. The default lamp ------------------------------------------------------------------- */

#define LAMP_SECONDS 60
#define LAMP_FRAMES ((int)(LAMP_SECONDS * RATE))
/* A pool event: the pool's share of the wax changes by this much in one frame (a blob landed
   on it or left it). */
#define POOL_CHANGE 0.01

enum { EVENT_SPLIT = 1, EVENT_MERGE = 2, EVENT_POOL = 4 };
/* How many motion frames nearest an event its jumps are measured against (their largest). */
#define NEIGHBOURS 30

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The largest jump among the NEIGHBOURS frames nearest frame f that no blend shapes: the
   outline's own motion then (blobs rise several cm/s, and thin tips of the field come and
   go), which the event's frames share. Busy stretches with events back to back reach
   farther for their neighbours. */
static double neighbouring_motion(const double *jump, const uint8_t *blend, int frames, int f)
{
    double largest = 0.0;
    int found = 0;
    for (int r = 1; found < NEIGHBOURS && (f - r >= 2 || f + r <= frames); r++)
        for (int side = -1; side <= 1; side += 2) {
            int k = f + side * r;
            if (k >= 2 && k <= frames && !blend[k] && found < NEIGHBOURS) {
                largest = fmax(largest, jump[k]);
                found++;
            }
        }
    return largest;
}

/* The default lamp as the program draws it, seed 1, for a minute: over the frames a split, a
   merge or the pool's taking in or giving up wax shapes (the event's frame and its blend's),
   how far the outline moves beyond its motion on the frames around; no more than
   JUMP_FLOOR_SHARE of the event frames may pass JUMP_LIMIT. Rising blobs move the outline 1 to 3 px a
   frame on their own, so here the bar is over the motion, not absolute. */
static void test_default_lamp_event_jumps_no_worse(void **state)
{
    (void)state;
    lava_session s;
    lava_camera cam;
    lava_demand d;
    open_default_lamp(&s, &cam, &d);
    double *jump = calloc(LAMP_FRAMES + 1, sizeof *jump);
    uint8_t *kind = calloc(LAMP_FRAMES + 1, 1);
    uint32_t *where = calloc(LAMP_FRAMES + 1, sizeof *where);
    assert_non_null(jump);
    assert_non_null(kind);
    assert_non_null(where);
    outline last, now;
    outline_init(&last);
    outline_init(&now);
    lava_stats was, st;
    assert_int_equal(lava_session_stats(&s, &was), 0);
    int planar = 0;
    for (int f = 1; f <= LAMP_FRAMES; f++) {
        step_one_frame(&s);
        lava_session_make_view_frame(&s, &cam, &planar, WIDTH, HEIGHT, RATE, &d, 1.0);
        assert_int_equal(lava_session_stats(&s, &st), 0);
        kind[f] = (st.splits > was.splits ? EVENT_SPLIT : 0) |
                  (st.merges > was.merges ? EVENT_MERGE : 0) |
                  (fabs(st.pool_fraction - was.pool_fraction) >= POOL_CHANGE ? EVENT_POOL : 0);
        was = st;
        outline_of_wax(&now, &s.wax, s.surface_first, &cam);
        if (f > 1)
            jump[f] = outline_jump(&last, &now, &where[f]);
        swap_outlines(&last, &now);
    }
    /* Frames the blends of events shape; the rest is the wax's motion. */
    uint8_t *blend = calloc(LAMP_FRAMES + 1, 1);
    double *motion = malloc((LAMP_FRAMES + 1) * sizeof *motion);
    assert_non_null(blend);
    assert_non_null(motion);
    for (int f = 1; f <= LAMP_FRAMES; f++)
        for (int k = 0; kind[f] && k < BLEND_FRAMES && f + k <= LAMP_FRAMES; k++)
            blend[f + k] = 1;
    int motion_frames = 0;
    for (int f = 2; f <= LAMP_FRAMES; f++)
        if (!blend[f])
            motion[motion_frames++] = jump[f];
    qsort(motion, (size_t)motion_frames, sizeof *motion, compare_doubles);
    assert_true(motion_frames > 0);

    double worst_by_kind[8] = {0}, at_event_max = 0.0, excess_max = -INFINITY;
    int events = 0, jumping = 0;
    for (int f = 2; f <= LAMP_FRAMES; f++) {
        if (!kind[f])
            continue;
        events++;
        /* Its frames: until its blend ends or the next event begins (which then answers for
           what follows, so no jump is counted twice). */
        double worst = 0.0;
        int worst_frame = f;
        for (int k = f; k < f + BLEND_FRAMES && k <= LAMP_FRAMES && (k == f || !kind[k]); k++)
            if (jump[k] > worst) {
                worst = jump[k];
                worst_frame = k;
            }
        double around = neighbouring_motion(jump, blend, LAMP_FRAMES, f);
        at_event_max = fmax(at_event_max, jump[f]);
        worst_by_kind[kind[f]] = fmax(worst_by_kind[kind[f]], worst);
        excess_max = fmax(excess_max, worst - around);
        if (worst > around + JUMP_LIMIT) {
            jumping++;
            print_message("  %6.2f s%s%s%s: %5.2f px at (%3u, %3u) %.2f s later; motion around "
                          "%5.2f px\n", f / RATE, kind[f] & EVENT_SPLIT ? " split" : "",
                          kind[f] & EVENT_MERGE ? " merge" : "",
                          kind[f] & EVENT_POOL ? " pool" : "", worst,
                          where[worst_frame] % WIDTH, where[worst_frame] / WIDTH,
                          (worst_frame - f) / RATE, around);
        }
    }
    double split_worst = fmax(worst_by_kind[EVENT_SPLIT], worst_by_kind[EVENT_SPLIT | EVENT_POOL]);
    double merge_worst = fmax(worst_by_kind[EVENT_MERGE], worst_by_kind[EVENT_MERGE | EVENT_POOL]);
    double pool_worst = 0.0;
    for (int k = 0; k < 8; k++)
        if (k & EVENT_POOL)
            pool_worst = fmax(pool_worst, worst_by_kind[k]);
    print_message("default lamp, %d s at 600x900: %llu splits, %llu merges, %d event frames, %d "
                  "of them jumping more than %.0f px beyond the motion around them (at most "
                  "%.2f px beyond). Largest jump on an event's frame %.2f px, over its blend: "
                  "split %.2f, merge %.2f, pool %.2f px. Motion alone (%d frames): median %.2f, "
                  "90%% %.2f, 99%% %.2f, largest %.2f px\n",
                  LAMP_SECONDS, (unsigned long long)st.splits, (unsigned long long)st.merges,
                  events, jumping, JUMP_LIMIT, excess_max, at_event_max, split_worst,
                  merge_worst, pool_worst, motion_frames, motion[motion_frames / 2],
                  motion[motion_frames * 9 / 10], motion[motion_frames * 99 / 100],
                  motion[motion_frames - 1]);
    assert_true(st.splits >= 2 && st.merges >= 2);
    assert_true(jumping <= JUMP_FLOOR_SHARE * events);
    free(blend);
    free(motion);
    free(jump);
    free(kind);
    free(where);
    outline_free(&last);
    outline_free(&now);
    lava_session_close(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_jump_is_how_far_the_outline_moved),
        cmocka_unit_test(test_pinch_off_and_merge_jumps_no_worse),
        cmocka_unit_test(test_default_lamp_event_jumps_no_worse),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
