/* How the lamp looks, as the headless renderer draws it:
   - reference frames (tests/ref/looks/NAME.png) of seeded moments of the shipped lamps in
     each look and backend: a frame that strays from its reference beyond a tolerance fails,
     so a change in the look is a decision (LAVA_LOOKS_UPDATE=1 build/tests/test_looks, or
     `make looks-ref`, draws them anew), not an accident;
   - the lamp as a light: the same pool of wax resting over the bulb and lifted up the bottle
     (the test backend's `lift`); with the bulb bare the table under the lamp is lit more
     (lit and full looks), so is the room beside it, and the liquid above where the pool was
     glows more (the full look); the plain look's fixed light does not change;
   - effects left out of a look (--look full-bloom): each changes the frame, and full without
     its own two is the lit look. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "app.h"
#include "camera.h"
#include "image.h"
#include "lathe.h"
#include "theme.h"

#define REFS LAVA_SOURCE_DIR "/tests/ref/looks"
#define FIXTURES LAVA_TEST_BUILD_DIR "/tests/fixtures"
#define REF_W 150
#define REF_H 225

/* A pixel differs when a channel is off by more than this (of 255); a frame strays when more
   than STRAY_SHARE of its pixels differ or its mean difference passes MEAN_LIMIT. Small
   enough to see a changed colour or light, blob or lens; large enough for rounding in
   another build of Mesa's llvmpipe. */
#define PIXEL_LIMIT 24
#define STRAY_SHARE 0.004
#define MEAN_LIMIT 1.0

typedef struct {
    unsigned char *rgb;
    int w, h;
} image;

/* Runs the program headless with args (NULL-terminated) into a w x h frame. */
static image render(const char *const *args, int w, int h)
{
    char out[] = "/tmp/lavalamp-looks-XXXXXX.png";
    int fd = mkstemps(out, 4);
    assert_true(fd >= 0);
    close(fd);
    char size[32];
    snprintf(size, sizeof size, "%dx%d", w, h);
    char *argv[32] = {"lavalamp", "--headless", "--size", size, "--output", out};
    int argc = 6;
    for (; *args && argc < 31; args++)
        argv[argc++] = (char *)*args;
    argv[argc] = NULL;
    assert_int_equal(lava_app_main(argc, argv), 0);
    image im = {0};
    char err[4096];
    assert_int_equal(lava_image_read_png(out, &im.rgb, &im.w, &im.h, err, sizeof err), 0);
    unlink(out);
    assert_int_equal(im.w, w);
    assert_int_equal(im.h, h);
    return im;
}

typedef struct {
    const char *name;
    const char *args[12];
} reference;

/* Seeded moments: the default lamp in each look with a column up and a pool (20 s), the
   other backends and two other lamps (colours, bulbs and bottles apart) in the look a
   software rasterizer gets by default. */
static const reference references[] = {
    {"astro-particles-lit", {"--seed", "1", "--frames", "80", "--rate", "4", "--look", "lit",
                             NULL}},
    {"astro-particles-full", {"--seed", "1", "--frames", "80", "--rate", "4", "--look",
                              "full", NULL}},
    {"astro-particles-plain", {"--seed", "1", "--frames", "80", "--rate", "4", "--look",
                               "plain", NULL}},
    {"astro-mesh-lit", {"--seed", "1", "--frames", "80", "--rate", "4", "--backend", "mesh",
                        "--look", "lit", NULL}},
    {"astro-box2d-lit", {"--seed", "1", "--frames", "80", "--rate", "4", "--backend", "box2d",
                         "--look", "lit", NULL}},
    {"night-light-lit", {"--seed", "2", "--frames", "120", "--rate", "4", "--theme",
                         "night-light", "--look", "lit", NULL}},
    {"jet-lit", {"--seed", "3", "--frames", "120", "--rate", "4", "--theme", "jet", "--look",
                 "lit", NULL}},
};

static void test_reference_frames(void **state)
{
    (void)state;
    int update = getenv("LAVA_LOOKS_UPDATE") && strcmp(getenv("LAVA_LOOKS_UPDATE"), "1") == 0;
    char err[4096];
    int strays = 0;
    for (size_t i = 0; i < sizeof references / sizeof references[0]; i++) {
        const reference *r = &references[i];
        image now = render(r->args, REF_W, REF_H);
        char path[4096];
        snprintf(path, sizeof path, "%s/%s.png", REFS, r->name);
        if (update) {
            mkdir(REFS, 0755);
            assert_int_equal(lava_image_write_png(path, now.rgb, now.w, now.h, err, sizeof err),
                             0);
            print_message("wrote %s\n", path);
            free(now.rgb);
            continue;
        }
        image ref = {0};
        if (lava_image_read_png(path, &ref.rgb, &ref.w, &ref.h, err, sizeof err) != 0)
            fail_msg("%s (LAVA_LOOKS_UPDATE=1 %s/tests/test_looks draws it)", err,
                     LAVA_TEST_BUILD_DIR);
        assert_int_equal(ref.w, REF_W);
        assert_int_equal(ref.h, REF_H);
        size_t pixels = (size_t)REF_W * REF_H, differ = 0;
        double sum = 0.0;
        for (size_t p = 0; p < pixels; p++) {
            int worst = 0;
            for (int c = 0; c < 3; c++) {
                int d = abs((int)now.rgb[3 * p + c] - (int)ref.rgb[3 * p + c]);
                sum += d;
                worst = d > worst ? d : worst;
            }
            differ += worst > PIXEL_LIMIT;
        }
        double share = (double)differ / (double)pixels, mean = sum / (3.0 * (double)pixels);
        print_message("%-22s %6.3f%% of pixels differ, mean difference %.3f of 255\n", r->name,
                      100.0 * share, mean);
        if (share > STRAY_SHARE || mean > MEAN_LIMIT) {
            char kept[4096];
            snprintf(kept, sizeof kept, "%s/tests/looks-%s.png", LAVA_TEST_BUILD_DIR, r->name);
            lava_image_write_png(kept, now.rgb, now.w, now.h, err, sizeof err);
            print_error("%s strays from its reference: %.2f%% of pixels off by more than %d "
                        "(at most %.2f%%), mean %.2f (at most %.2f); this frame is %s, and if "
                        "the change is meant, `make looks-ref` draws the references anew\n",
                        r->name, 100.0 * share, PIXEL_LIMIT, 100.0 * STRAY_SHARE, mean,
                        MEAN_LIMIT, kept);
            strays++;
        }
        free(now.rgb);
        free(ref.rgb);
    }
    assert_int_equal(strays, 0);
}

/* ---- The lamp as a light ------------------------------------------------------------------ */

#define LIGHT_W 256
#define LIGHT_H 512

typedef struct {
    image im;
    lava_camera camera;
    lava_theme theme;
} lamp_frame;

static lamp_frame lamp_with_pool(const char *look, const char *lift)
{
    lamp_frame f;
    char err[8192], path[4096];
    assert_int_equal(lava_theme_find("astro", path, sizeof path, err, sizeof err), 0);
    assert_int_equal(lava_theme_load(path, &f.theme, err, sizeof err, NULL, NULL), 0);
    char set_lift[64];
    snprintf(set_lift, sizeof set_lift, "lift=%s", lift);
    const char *args[] = {"--theme", "astro", "--backend", "good", "--backend-dir", FIXTURES,
                          "--set", "balls=64", "--set", "level=0.16", "--set", set_lift,
                          "--look", look, NULL};
    f.im = render(args, LIGHT_W, LIGHT_H);
    double bottom, top, radius;
    lava_lathe_bounds(&f.theme, &bottom, &top, &radius);
    lava_camera_init(&f.camera, (float)bottom, (float)top, (float)radius, LIGHT_W, LIGHT_H);
    return f;
}

/* Mean brightness (sum of the channels, 0..3) of the 5x5 pixels around a point. */
static double brightness_at(const lamp_frame *f, double x, double y, double z)
{
    float p[3] = {(float)x, (float)y, (float)z}, fx, fy;
    assert_int_equal(lava_camera_project(&f->camera, p, f->im.w, f->im.h, &fx, &fy), 0);
    int px = (int)floorf(fx), py = (int)floorf(fy);
    assert_true(px >= 2 && py >= 2 && px < f->im.w - 2 && py < f->im.h - 2);
    double sum = 0.0;
    for (int dy = -2; dy <= 2; dy++)
        for (int dx = -2; dx <= 2; dx++) {
            const unsigned char *q = &f->im.rgb[3 * ((size_t)(py + dy) * f->im.w + px + dx)];
            sum += (q[0] + q[1] + q[2]) / 255.0;
        }
    return sum / 25.0;
}

/* The table in front of the base; the liquid on the axis a third of the way up (above the
   resting pool, below the lifted one); the glow on the room beside the bottle, over the
   background's own brightness. */
static void measure(const lamp_frame *f, double *table, double *liquid, double *glow)
{
    double front = 1.25 * f->theme.base[0].bottom;
    *table = brightness_at(f, 0.0, -lava_theme_base_height(&f->theme), front);
    *liquid = brightness_at(f, 0.0, 0.33 * f->theme.bottle.height, 0.0);
    lava_rgb bg = f->theme.background;
    *glow = brightness_at(f, f->theme.base[0].bottom, 0.3 * f->theme.bottle.height, 0.0) -
            (bg.r + bg.g + bg.b);
}

static void test_light_follows_the_wax(void **state)
{
    (void)state;
    double table_down, liquid_down, glow_down, table_up, liquid_up, glow_up;
    static const char *const looks[] = {"lit", "full"};
    for (int k = 0; k < 2; k++) {
        lamp_frame down = lamp_with_pool(looks[k], "0"), up = lamp_with_pool(looks[k], "0.6");
        measure(&down, &table_down, &liquid_down, &glow_down);
        measure(&up, &table_up, &liquid_up, &glow_up);
        print_message("%s: table %.3f with the pool over the bulb, %.3f with it up (x%.2f); "
                      "liquid above the pool %.3f and %.3f (x%.2f); glow on the room %.3f and "
                      "%.3f (x%.2f)\n", looks[k], table_down, table_up, table_up / table_down,
                      liquid_down, liquid_up, liquid_up / liquid_down, glow_down, glow_up,
                      glow_up / glow_down);
        if (!(table_up > 1.3 * table_down))
            fail_msg("%s: the table is lit %.3f with the pool over the bulb and %.3f with it "
                     "up: not 30%% more with the bulb bare", looks[k], table_down, table_up);
        if (!(glow_down > 0.02 && glow_up > 1.3 * glow_down))
            fail_msg("%s: the room beside the lamp is lit %.3f over its background with the "
                     "pool over the bulb and %.3f with it up: not a glow 30%% brighter with the "
                     "bulb bare", looks[k], glow_down, glow_up);
        if (k == 1 && !(liquid_up > 1.1 * liquid_down))
            fail_msg("full: the liquid above the resting pool glows %.3f, %.3f with the pool "
                     "up: not 10%% more out of its shadow", liquid_down, liquid_up);
        free(down.im.rgb);
        free(up.im.rgb);
    }
    lamp_frame down, up;

    /* The plain look's light is fixed: the table is lit the same either way, the room not
       at all. */
    down = lamp_with_pool("plain", "0");
    up = lamp_with_pool("plain", "0.6");
    measure(&down, &table_down, &liquid_down, &glow_down);
    measure(&up, &table_up, &liquid_up, &glow_up);
    if (!(fabs(table_up - table_down) < 0.01))
        fail_msg("plain look: the table is lit %.3f and %.3f", table_down, table_up);
    if (!(fabs(glow_down) < 0.01 && fabs(glow_up) < 0.01))
        fail_msg("plain look: the room beside the lamp is %.3f and %.3f over its background",
                 glow_down, glow_up);
    free(down.im.rgb);
    free(up.im.rgb);
}

/* A look with effects left out: full without its liquid light and bloom is the lit look,
   byte for byte; each effect left out alone changes the frame. */
static void test_effects_left_out(void **state)
{
    (void)state;
    const char *looks[] = {"lit", "full-liquid-bloom", "full", "full-bloom", "full-liquid",
                           "lit-lens", "lit-room"};
    image im[7];
    for (int i = 0; i < 7; i++) {
        const char *args[] = {"--seed", "1", "--frames", "80", "--rate", "4", "--look", looks[i],
                              NULL};
        im[i] = render(args, REF_W, REF_H);
    }
    size_t bytes = (size_t)REF_W * REF_H * 3;
    assert_memory_equal(im[0].rgb, im[1].rgb, bytes);
    const int pairs[4][2] = {{2, 3}, {2, 4}, {0, 5}, {0, 6}};
    for (int k = 0; k < 4; k++)
        if (memcmp(im[pairs[k][0]].rgb, im[pairs[k][1]].rgb, bytes) == 0)
            fail_msg("--look %s draws what --look %s does", looks[pairs[k][1]],
                     looks[pairs[k][0]]);
    for (int i = 0; i < 7; i++)
        free(im[i].rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_effects_left_out),
        cmocka_unit_test(test_light_follows_the_wax),
        cmocka_unit_test(test_reference_frames),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
