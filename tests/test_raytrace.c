/* The ray tracer gets right what a ray tracer must: a liquid-filled tube magnifies a rod on
   its axis by the liquid's index, an empty bottle leaves the background where it was but for
   its walls, a lamp of lossless glass and liquid in a white room is white (what the
   interfaces reflect and transmit adds up to what came in), the image is the same whatever
   the threads, and a headless frame of the default lamp shows its wax inside the glass. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "geometry.h"
#include "lathe.h"
#include "raytrace.h"
#include "session.h"
#include "theme.h"

#define W 200
#define H 120

/* A straight tube of glass on no base, under no cap, in a room with no bulb. */
static void tube_theme(lava_theme *t, double radius, double liquid_index)
{
    memset(t, 0, sizeof *t);
    snprintf(t->name, sizeof t->name, "tube");
    t->bottle.height = 40.0;
    t->bottle.degree = 0;
    t->bottle.coeff[0] = radius;
    t->bottle.min_radius = t->bottle.max_radius = radius;
    t->glass_thickness = 0.2;
    t->liquid_index = liquid_index;
    t->wax_light_depth = 0.01; /* an opaque rod */
    t->glass = (lava_rgb){1, 1, 1};
    t->liquid = (lava_rgb){1, 1, 1};
    t->background = (lava_rgb){1, 1, 1};
}

/* Camera matrices (column-major) looking along -z at (0, 20, 0) from z = 100: orthographic
   over half_width cm across, or a perspective of the same width at the axis. */
static void camera(lava_trace_scene *s, int orthographic, double half_width)
{
    double aspect = (double)W / H, n = 1.0, f = 300.0;
    float view[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, -20, -100, 1};
    memcpy(s->view, view, sizeof view);
    memset(s->projection, 0, sizeof s->projection);
    if (orthographic) {
        double r = half_width, t = half_width / aspect;
        s->projection[0] = (float)(1.0 / r);
        s->projection[5] = (float)(1.0 / t);
        s->projection[10] = (float)(-2.0 / (f - n));
        s->projection[14] = (float)(-(f + n) / (f - n));
        s->projection[15] = 1.0f;
    } else {
        double t = half_width / aspect / 100.0; /* tan of half the vertical field */
        s->projection[0] = (float)(1.0 / (t * aspect));
        s->projection[5] = (float)(1.0 / t);
        s->projection[10] = (float)(-(f + n) / (f - n));
        s->projection[11] = -1.0f;
        s->projection[14] = (float)(-2.0 * f * n / (f - n));
    }
}

static void white(void *user, const float d[3], float rgb[3])
{
    (void)user;
    (void)d;
    rgb[0] = rgb[1] = rgb[2] = 1.0f;
}

/* Vertical stripes by the ray's direction across. */
static void stripes(void *user, const float d[3], float rgb[3])
{
    (void)user;
    float v = sinf(100.0f * atan2f(d[0], -d[2])) > 0.0f ? 1.0f : 0.0f;
    rgb[0] = rgb[1] = rgb[2] = v;
}

/* A vertical cylinder of radius r on the axis, y from 5 to 35, sides only. */
static void rod(lava_geometry *g, double r)
{
    const int seg = 128;
    lava_geometry_reserve(g, 2 * seg, 6 * seg);
    for (int i = 0; i < seg; i++) {
        double a = 2.0 * M_PI * i / seg;
        float n[3] = {(float)cos(a), 0.0f, (float)sin(a)};
        float lo[3] = {(float)(r * n[0]), 5.0f, (float)(r * n[2])};
        float hi[3] = {lo[0], 35.0f, lo[2]};
        lava_geometry_push_vertex(g, lo, n, 0.0f);
        lava_geometry_push_vertex(g, hi, n, 0.0f);
    }
    for (int i = 0; i < seg; i++) {
        uint32_t a = 2 * i, b = 2 * i + 1, c = 2 * ((i + 1) % seg), d = c + 1;
        lava_geometry_push_triangle(g, a, d, c);
        lava_geometry_push_triangle(g, a, b, d);
    }
}

static float *render(const lava_trace_scene *s, int samples, int threads)
{
    float *rgb = malloc((size_t)W * H * 3 * sizeof *rgb);
    assert_non_null(rgb);
    lava_trace_options o = {.width = W, .height = H, .samples = samples, .threads = threads,
                            .seed = 7};
    char err[256];
    assert_int_equal(lava_trace_render(s, &o, rgb, err, sizeof err), 0);
    return rgb;
}

/* Pixels of the middle row darker than half: the rod's width on screen. */
static int dark_run(const float *rgb)
{
    int count = 0;
    for (int x = 0; x < W; x++)
        if (rgb[((size_t)(H / 2) * W + x) * 3] < 0.5f)
            count++;
    return count;
}

static double rod_width_cm(double liquid_index)
{
    lava_theme t;
    tube_theme(&t, 4.0, liquid_index);
    lava_lathe_options lo = {512, 0.5};
    lava_lamp_geometry lamp;
    memset(&lamp, 0, sizeof lamp);
    assert_int_equal(lava_lathe_build_lamp_ex(&t, &lo, &lamp), 0);
    lava_geometry wax;
    memset(&wax, 0, sizeof wax);
    rod(&wax, 0.5);
    /* A black rod matched to the liquid: no reflection from it at grazing rays. */
    lava_trace_scene s = {.theme = &t, .lamp = &lamp, .wax = &wax, .environment = white,
                          .wax_index = liquid_index};
    camera(&s, 1, 5.0);
    float *rgb = render(&s, 4, 0);
    double width = dark_run(rgb) * (10.0 / W);
    printf("index %.2f: rod %.4f cm\n", liquid_index, width);
    free(rgb);
    lava_geometry_free(&wax);
    lava_lathe_free(&lamp);
    return width;
}

/* Seen from far off, a ray at distance h from the axis of a tube of concentric interfaces
   passes the axis at h / n in a medium of index n (n h is kept across each one), so a rod on
   the axis of a liquid-filled tube looks n times as wide, whatever the glass. */
static void test_tube_magnifies_rod_by_liquid_index(void **state)
{
    (void)state;
    double plain = rod_width_cm(1.0), water = rod_width_cm(1.33), dense = rod_width_cm(1.5);
    const double px = 10.0 / W;
    assert_true(fabs(plain - 1.0) <= 1.01 * px);
    assert_true(fabs(water - 1.33) <= 1.01 * px);
    assert_true(fabs(dense - 1.5) <= 1.01 * px);
}

/* Pearson correlation of two images' middle columns (|u| < 0.1 of the half-width, u = 0 on
   the axis), each column's mean over rows H/4 to 3H/4: the stripes, without the speckle
   of the few paths each pixel sends off as reflections. */
static double middle_correlation(const float *a, const float *b)
{
    double sa = 0, sb = 0, saa = 0, sbb = 0, sab = 0;
    int n = 0;
    for (int x = 0; x < W; x++) {
        if (fabs((x + 0.5) / W * 2.0 - 1.0) >= 0.1)
            continue;
        double p = 0.0, q = 0.0;
        for (int y = H / 4; y < 3 * H / 4; y++) {
            p += a[((size_t)y * W + x) * 3];
            q += b[((size_t)y * W + x) * 3];
        }
        sa += p;
        sb += q;
        saa += p * p;
        sbb += q * q;
        sab += p * q;
        n++;
    }
    double cov = sab / n - sa / n * sb / n;
    double va = saa / n - sa / n * sa / n, vb = sbb / n - sb / n * sb / n;
    return cov / sqrt(va * vb);
}

/* An empty bottle (air inside, thin glass) in front of stripes: outside its outline the
   background is exactly the room's; through its middle, where the walls are nearly square
   to the ray, the stripes are where they were (the glass's reflections, some 15% of the
   light, lie over them). Filled with liquid, the middle is magnified and they are not. */
static void test_empty_bottle_leaves_background(void **state)
{
    (void)state;
    lava_theme t;
    tube_theme(&t, 3.0, 1.0);
    t.glass_thickness = 0.05;
    lava_lamp_geometry lamp;
    memset(&lamp, 0, sizeof lamp);
    assert_int_equal(lava_lathe_build_lamp(&t, &lamp), 0);
    lava_trace_scene bare = {.theme = &t, .environment = stripes};
    camera(&bare, 0, 8.0);
    lava_trace_scene with = bare;
    with.lamp = &lamp;
    float *a = render(&bare, 4, 0), *b = render(&with, 4, 0);
    /* The tube spans 3/8 of the half-width either side of the axis. */
    double outside = 0.0;
    int n_out = 0;
    for (int y = 0; y < H; y++)
        for (int x = 0; x < W; x++)
            if (fabs((x + 0.5) / W * 2.0 - 1.0) > 0.45) {
                outside += fabs(a[((size_t)y * W + x) * 3] - b[((size_t)y * W + x) * 3]);
                n_out++;
            }
    assert_true(outside / n_out < 1e-6);
    double empty = middle_correlation(a, b);
    free(b);
    lava_lathe_free(&lamp);
    tube_theme(&t, 3.0, 1.33);
    t.glass_thickness = 0.05;
    memset(&lamp, 0, sizeof lamp);
    assert_int_equal(lava_lathe_build_lamp(&t, &lamp), 0);
    b = render(&with, 4, 0);
    double filled = middle_correlation(a, b);
    printf("middle correlation: empty %.3f, filled %.3f\n", empty, filled);
    assert_true(empty > 0.9);
    assert_true(filled < 0.5);
    free(a);
    free(b);
    lava_lathe_free(&lamp);
}

/* Lossless glass and liquid in a white room: whatever each interface reflects and
   transmits, every path ends in the room with all it carried, so every pixel is 1 (but for
   a path cut short, below). */
static void test_lossless_lamp_in_white_room_is_white(void **state)
{
    (void)state;
    lava_theme t;
    tube_theme(&t, 4.0, 1.37);
    lava_lamp_geometry lamp;
    memset(&lamp, 0, sizeof lamp);
    assert_int_equal(lava_lathe_build_lamp(&t, &lamp), 0);
    lava_trace_scene s = {.theme = &t, .lamp = &lamp, .environment = white};
    camera(&s, 0, 8.0);
    float *rgb = render(&s, 2, 0);
    double sum = 0.0;
    int off = 0;
    for (size_t i = 0; i < (size_t)W * H * 3; i++) {
        sum += fabs(rgb[i] - 1.0);
        off += fabs(rgb[i] - 1.0) > 1e-5;
    }
    /* A path may be cut after its last interface: one that enters the glass at the
       outline's very edge meets its outer wall again at the critical angle and runs round
       inside it, each bounce nearly a total reflection. */
    printf("off %d of %d, mean %g\n", off, W * H * 3, sum / (W * H * 3));
    assert_true(off <= W * H * 3 / 1000);
    assert_true(sum / (W * H * 3) < 1e-4);
    free(rgb);
    lava_lathe_free(&lamp);
    /* And the split itself: reflected plus transmitted is what came in, reflection at
       normal incidence is ((n1 - n2) / (n1 + n2))^2, and past the critical angle all. */
    assert_true(fabs(lava_trace_fresnel(1.0, 1.5, 1.0) - 0.04) < 1e-9);
    assert_true(fabs(lava_trace_fresnel(1.5, 1.0, 1.0) - 0.04) < 1e-9);
    assert_true(lava_trace_fresnel(1.5, 1.0, cos(asin(1.0 / 1.5) + 0.01)) == 1.0);
    for (double c = 0.0; c <= 1.0; c += 0.05) {
        double r = lava_trace_fresnel(1.0, 1.37, c);
        assert_true(r >= 0.0 && r <= 1.0);
    }
}

/* The default lamp, traced headless through the session as the program does: wax-coloured
   (red over green and blue) pixels inside the glass's outline, none outside it, and the
   same image from one thread as from three. */
static void test_default_lamp_traced(void **state)
{
    (void)state;
    lava_session s;
    lava_session_config c = {0};
    c.seed = 1;
    char err[4096];
    assert_int_equal(lava_session_open(&s, &c, "astro", NULL, err, sizeof err), 0);
    for (int i = 0; i < 450; i++)
        lava_session_step(&s, 1.0 / 30.0);
    const int w = 60, h = 90;
    lava_camera cam;
    lava_session_camera(&s, w, h, &cam);
    lava_demand d;
    lava_session_view_demand(&s, &cam, w, h, 30.0, &d);
    d.wants = LAVA_WANT_SURFACE;
    lava_surface_fields fields;
    memset(&fields, 0, sizeof fields);
    s.fields = &fields;
    lava_session_make_view_frame(&s, &cam, NULL, w, h, 30.0, &d, 1.0);
    assert_true(fields.group_count > 0);
    lava_trace_scene ts = {.theme = &s.theme, .lamp = &s.lamp_geometry, .wax = &s.wax,
                           .fields = &fields, .table = 1};
    memcpy(ts.view, cam.view, sizeof ts.view);
    memcpy(ts.projection, cam.projection, sizeof ts.projection);
    float *one = malloc((size_t)w * h * 3 * sizeof *one), *three = malloc((size_t)w * h * 3 * 4);
    assert_non_null(one);
    assert_non_null(three);
    lava_trace_options o = {.width = w, .height = h, .samples = 8, .threads = 1, .seed = 1};
    assert_int_equal(lava_trace_render(&ts, &o, one, err, sizeof err), 0);
    o.threads = 3;
    assert_int_equal(lava_trace_render(&ts, &o, three, err, sizeof err), 0);
    assert_memory_equal(one, three, (size_t)w * h * 3 * sizeof *one);
    unsigned char *px = malloc((size_t)w * h * 3);
    assert_non_null(px);
    lava_trace_to_srgb(one, w, h, px);
    /* The glass's outline, row by row: its silhouette in the axis plane, projected. */
    int *left = malloc(sizeof(int) * h), *right = malloc(sizeof(int) * h);
    assert_non_null(left);
    assert_non_null(right);
    for (int y = 0; y < h; y++) {
        left[y] = w;
        right[y] = -1;
    }
    for (double yy = 0.0; yy <= s.theme.bottle.height; yy += 0.02) {
        double r = lava_bottle_radius(&s.theme.bottle, yy) + s.theme.glass_thickness;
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
    int inside = 0, outside = 0;
    for (int y = 0; y < h; y++)
        for (int x = 0; x < w; x++) {
            const unsigned char *p = &px[((size_t)y * w + x) * 3];
            int waxy = p[0] > 90 && p[0] > 2 * p[1] && p[0] > 2 * p[2];
            if (waxy && x >= left[y] && x <= right[y])
                inside++;
            else if (waxy)
                outside++;
        }
    free(left);
    free(right);
    assert_true(inside > 40);
    assert_true(outside <= inside / 20);
    free(px);
    free(one);
    free(three);
    lava_surface_fields_free(&fields);
    lava_session_close(&s);
}

static void test_bad_options_refused(void **state)
{
    (void)state;
    lava_theme t;
    tube_theme(&t, 4.0, 1.37);
    lava_trace_scene s = {.theme = &t};
    camera(&s, 0, 8.0);
    float rgb[3];
    char err[256] = "";
    lava_trace_options o = {.width = 1, .height = 1, .samples = 0};
    assert_int_equal(lava_trace_render(&s, &o, rgb, err, sizeof err), -1);
    assert_non_null(strstr(err, "1..65536"));
    o.samples = 1;
    memset(s.projection, 0, sizeof s.projection);
    assert_int_equal(lava_trace_render(&s, &o, rgb, err, sizeof err), -1);
    assert_non_null(strstr(err, "camera"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tube_magnifies_rod_by_liquid_index),
        cmocka_unit_test(test_empty_bottle_leaves_background),
        cmocka_unit_test(test_lossless_lamp_in_white_room_is_white),
        cmocka_unit_test(test_default_lamp_traced),
        cmocka_unit_test(test_bad_options_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
