/* Headless smoke test: every shipped theme renders a 256x512 frame in which the glass shows
   the liquid's tint, the wax its colour (lit per vertex and per pixel alike), the base its
   colour and the far background the theme's background, at
   positions computed from the theme and the same camera the program uses. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "app.h"
#include "camera.h"
#include "image.h"
#include "lathe.h"
#include "theme.h"

#define WIDTH 256
#define HEIGHT 512
#define FIXTURES LAVA_TEST_BUILD_DIR "/tests/fixtures"

typedef struct { double r, g, b; } colour;

typedef struct frame {
    unsigned char *rgb;
    int w, h;
    lava_theme theme;
    lava_camera camera;
} frame;

static colour rgb_of(lava_rgb c) { return (colour){c.r, c.g, c.b}; }
static colour sub(colour a, colour b) { return (colour){a.r - b.r, a.g - b.g, a.b - b.b}; }
static double dot(colour a, colour b) { return a.r * b.r + a.g * b.g + a.b * b.b; }
static double len(colour a) { return sqrt(dot(a, a)); }

/* Mean colour of the 3x3 patch around a pixel. */
static colour pixel(const frame *f, int x, int y)
{
    colour sum = {0, 0, 0};
    int n = 0;
    for (int dy = -1; dy <= 1; dy++)
        for (int dx = -1; dx <= 1; dx++) {
            int px = x + dx, py = y + dy;
            if (px < 0 || py < 0 || px >= f->w || py >= f->h)
                continue;
            const unsigned char *p = &f->rgb[3 * ((size_t)py * f->w + px)];
            sum.r += p[0] / 255.0;
            sum.g += p[1] / 255.0;
            sum.b += p[2] / 255.0;
            n++;
        }
    return (colour){sum.r / n, sum.g / n, sum.b / n};
}

static void project(const frame *f, double x, double y, double z, int *px, int *py)
{
    float p[3] = {(float)x, (float)y, (float)z}, fx, fy;
    assert_int_equal(lava_camera_project(&f->camera, p, f->w, f->h, &fx, &fy), 0);
    *px = (int)floorf(fx);
    *py = (int)floorf(fy);
    assert_true(*px >= 1 && *px < f->w - 1 && *py >= 1 && *py < f->h - 1);
}

/* A width x height frame; extra: more options (NULL-terminated), e.g. a fixed grid_cell. */
static void render_with(const char *theme_path, frame *f, int width, int height,
                        const char *const *extra)
{
    char err[8192];
    assert_int_equal(lava_theme_load(theme_path, &f->theme, err, sizeof err, NULL, NULL), 0);
    char out[] = "/tmp/lavalamp-smoke-XXXXXX.png";
    int fd = mkstemps(out, 4);
    assert_true(fd >= 0);
    close(fd);
    char size[32];
    snprintf(size, sizeof size, "%dx%d", width, height);
    char *argv[24] = {"lavalamp", "--headless", "--theme", (char *)theme_path,
                      "--backend", "good", "--backend-dir", FIXTURES,
                      "--size", size, "--output", out};
    int argc = 12;
    for (; extra && *extra && argc < 23; extra++)
        argv[argc++] = (char *)*extra;
    argv[argc] = NULL;
    assert_int_equal(lava_app_main(argc, argv), 0);
    assert_int_equal(lava_image_read_png(out, &f->rgb, &f->w, &f->h, err, sizeof err), 0);
    unlink(out);
    assert_int_equal(f->w, width);
    assert_int_equal(f->h, height);
    double bottom, top, radius;
    lava_lathe_bounds(&f->theme, &bottom, &top, &radius);
    lava_camera_init(&f->camera, (float)bottom, (float)top, (float)radius, width, height);
}

static void render(const char *theme_path, frame *f)
{
    render_with(theme_path, f, WIDTH, HEIGHT, NULL);
}

/* Seen through the glass, the background moves towards the liquid's colour: the difference
   from the background is clear and points the way the liquid tint does. */
static void check_liquid(const frame *f, const char *name)
{
    const lava_theme *t = &f->theme;
    colour bg = rgb_of(t->background), tint = sub(rgb_of(t->liquid), bg);
    double fractions[] = {0.45, 0.6, 0.75};
    double across[] = {0.0, 0.35};
    for (size_t i = 0; i < 3; i++)
        for (size_t k = 0; k < 2; k++) {
            double y = t->bottle.height * fractions[i];
            double r = lava_bottle_radius(&t->bottle, y);
            int px, py;
            project(f, across[k] * r, y, 0.0, &px, &py);
            colour c = sub(pixel(f, px, py), bg);
            double cosine = dot(c, tint) / (len(c) * len(tint) + 1e-12);
            if (len(c) < 0.04 || cosine < 0.8)
                fail_msg("%s: glass at y=%.1f cm (pixel %d,%d) is not liquid-tinted: "
                         "|change| %.3f, cos %.2f", name, y, px, py, len(c), cosine);
        }
}

/* The base's front, mid-height of its tallest section: the base colour, lit. */
static void check_base(const frame *f, const char *name)
{
    const lava_theme *t = &f->theme;
    double y = -lava_theme_base_height(t), best_y = 0, best_h = -1, best_r = 0;
    for (int i = 0; i < t->base_count; i++) {
        const lava_section *s = &t->base[i];
        if (s->height > best_h) {
            best_h = s->height;
            best_y = y + s->height * 0.5;
            best_r = lava_section_radius(s, 0.5);
        }
        y += s->height;
    }
    assert_true(best_h > 0);
    int px, py;
    project(f, 0.3 * best_r, best_y, 0.95 * best_r * sqrt(1 - 0.09), &px, &py);
    colour c = pixel(f, px, py), base = rgb_of(t->base_colour), bg = rgb_of(t->background);
    /* Lighting scales the base colour by a shade factor; what is left over (ambient tint,
       a little specular) must be small, and the pixel must not be the background. */
    double shade = dot(c, base) / (dot(base, base) + 1e-12);
    shade = fmin(1.6, fmax(0.4, shade));
    colour lit = {base.r * shade, base.g * shade, base.b * shade};
    if (len(sub(c, lit)) > 0.06 || len(sub(c, bg)) < 4.0 / 255.0)
        fail_msg("%s: base at y=%.1f (pixel %d,%d) is (%.2f %.2f %.2f), not the base colour "
                 "(%.2f %.2f %.2f) lit (shade %.2f, off by %.3f)", name, best_y, px, py, c.r,
                 c.g, c.b, base.r, base.g, base.b, shade, len(sub(c, lit)));
}

/* Far from the lamp, above the table: exactly the background. */
static void check_background(const frame *f, const char *name)
{
    const lava_theme *t = &f->theme;
    colour bg = rgb_of(t->background);
    double y = t->bottle.height * 0.6;
    float p[3] = {(float)(lava_lathe_silhouette_radius(t, y) * 1.8 + 1.0), (float)y, 0}, fx, fy;
    assert_int_equal(lava_camera_project(&f->camera, p, f->w, f->h, &fx, &fy), 0);
    int points[][2] = {{2, 2}, {f->w - 3, 2}, {(int)fx, (int)fy}, {f->w - 1 - (int)fx, (int)fy}};
    for (size_t i = 0; i < 4; i++) {
        int x = points[i][0], yy = points[i][1];
        if (x < 1 || x >= f->w - 1)
            continue;
        colour c = pixel(f, x, yy);
        if (len(sub(c, bg)) > 2.5 / 255.0)
            fail_msg("%s: pixel %d,%d is (%.3f %.3f %.3f), background is (%.3f %.3f %.3f)",
                     name, x, yy, c.r, c.g, c.b, bg.r, bg.g, bg.b);
    }
}

/* The fixture's pool (a ring of balls at 0.45 of the radius, 5% up the bottle) seen at its
   front, against the liquid alone above it (30% up): the wax is clearly there, and its
   pixel is away from the liquid's towards the wax's colour. Returns the pool's pixel. */
static colour check_wax(const frame *f, const char *name, const char *how)
{
    const lava_theme *t = &f->theme;
    double y = t->bottle.height * 0.05, r = lava_bottle_radius(&t->bottle, y * 0.5) * 0.45;
    int px, py, lx, ly;
    project(f, 0.0, y, r, &px, &py);
    project(f, 0.0, t->bottle.height * 0.3, 0.0, &lx, &ly);
    colour c = pixel(f, px, py), liquid = pixel(f, lx, ly);
    colour wax = {0.8 * t->wax.r + 0.2 * t->wax_hot.r, 0.8 * t->wax.g + 0.2 * t->wax_hot.g,
                  0.8 * t->wax.b + 0.2 * t->wax_hot.b};
    colour away = sub(c, liquid), towards = sub(wax, liquid);
    double cosine = dot(away, towards) / (len(away) * len(towards) + 1e-12);
    if (!(len(away) > 0.06) || !(cosine > 0.5))
        fail_msg("%s (%s): pool front at pixel %d,%d is (%.3f %.3f %.3f): not the wax "
                 "(%.3f %.3f %.3f) in the liquid (%.3f %.3f %.3f; cos %.2f)", name, how, px,
                 py, c.r, c.g, c.b, wax.r, wax.g, wax.b, liquid.r, liquid.g, liquid.b, cosine);
    return c;
}

static void test_every_theme(void **state)
{
    (void)state;
    DIR *dir = opendir(LAVA_SOURCE_DIR "/themes");
    assert_non_null(dir);
    struct dirent *e;
    int themes = 0;
    static frame f;
    while ((e = readdir(dir)) != NULL) {
        size_t n = strlen(e->d_name);
        if (n < 5 || strcmp(e->d_name + n - 4, ".cfg") != 0)
            continue;
        char path[4096];
        snprintf(path, sizeof path, "%s/themes/%s", LAVA_SOURCE_DIR, e->d_name);
        render(path, &f);
        check_liquid(&f, e->d_name);
        check_base(&f, e->d_name);
        check_background(&f, e->d_name);
        free(f.rgb);
        f.rgb = NULL;
        /* The same surface (0.5 cm cells) in two sizes: a few pixels a cell at 256x512, so lit
           per vertex; four times that at 1024x2048, so lit per pixel. The two agree. */
        static const char *const cells[] = {"--set", "grid_cell=0.5", NULL};
        render_with(path, &f, WIDTH, HEIGHT, cells);
        colour per_vertex = check_wax(&f, e->d_name, "lit per vertex");
        free(f.rgb);
        f.rgb = NULL;
        render_with(path, &f, 4 * WIDTH, 4 * HEIGHT, cells);
        colour per_pixel = check_wax(&f, e->d_name, "lit per pixel");
        if (!(len(sub(per_vertex, per_pixel)) < 0.03))
            fail_msg("%s: the pool's front lit per vertex (%.3f %.3f %.3f) and per pixel "
                     "(%.3f %.3f %.3f) differ", e->d_name, per_vertex.r, per_vertex.g,
                     per_vertex.b, per_pixel.r, per_pixel.g, per_pixel.b);
        free(f.rgb);
        f.rgb = NULL;
        themes++;
    }
    closedir(dir);
    assert_true(themes >= 6);
}

/* The default lamp with its own backend, seeded, --start as asked. */
static void render_default(const char *start, frame *f)
{
    char err[8192];
    const char *theme = LAVA_SOURCE_DIR "/themes/astro.cfg";
    assert_int_equal(lava_theme_load(theme, &f->theme, err, sizeof err, NULL, NULL), 0);
    char out[] = "/tmp/lavalamp-warm-XXXXXX.png";
    int fd = mkstemps(out, 4);
    assert_true(fd >= 0);
    close(fd);
    char *argv[] = {"lavalamp", "--headless", "--theme", (char *)theme, "--backend-dir",
                    LAVA_TEST_BUILD_DIR "/backends", "--size", "256x512", "--seed", "3",
                    "--start", (char *)start, "--output", out, NULL};
    assert_int_equal(lava_app_main((int)(sizeof argv / sizeof *argv) - 1, argv), 0);
    assert_int_equal(lava_image_read_png(out, &f->rgb, &f->w, &f->h, err, sizeof err), 0);
    unlink(out);
    double bottom, top, radius;
    lava_lathe_bounds(&f->theme, &bottom, &top, &radius);
    lava_camera_init(&f->camera, (float)bottom, (float)top, (float)radius, f->w, f->h);
}

/* Pixels of the glass from 30% to 95% of its height where `warm` shows wax over what `cold`
   shows there (the liquid alone, in a cold lamp whose wax is pooled at the bottom). */
static int wax_pixels_above_pool(const frame *warm, const frame *cold)
{
    const lava_theme *t = &cold->theme;
    colour wax = rgb_of(t->wax);
    int count = 0, y0, y1, unused;
    project(cold, 0.0, 0.95 * t->bottle.height, 0.0, &unused, &y0);
    project(cold, 0.0, 0.30 * t->bottle.height, 0.0, &unused, &y1);
    for (int py = y0; py <= y1; py++) {
        double y = t->bottle.height * (0.30 + 0.65 * (double)(y1 - py) / (double)(y1 - y0));
        int left, right;
        project(cold, -0.8 * lava_bottle_radius(&t->bottle, y), y, 0.0, &left, &unused);
        project(cold, 0.8 * lava_bottle_radius(&t->bottle, y), y, 0.0, &right, &unused);
        for (int px = left; px <= right; px++) {
            colour liquid = pixel(cold, px, py), away = sub(pixel(warm, px, py), liquid);
            colour towards = sub(wax, liquid);
            double cosine = dot(away, towards) / (len(away) * len(towards) + 1e-12);
            count += len(away) > 0.06 && cosine > 0.5;
        }
    }
    return count;
}

/* --start warm: the first frame already shows wax risen into the glass, where a cold start
   shows only liquid above the pool; and a headless warm start is the same for a seed. */
static void test_warm_start(void **state)
{
    (void)state;
    static frame cold, warm, again;
    render_default("cold", &cold);
    render_default("warm", &warm);
    render_default("warm", &again);
    int risen = wax_pixels_above_pool(&warm, &cold);
    int in_cold = wax_pixels_above_pool(&cold, &cold);
    print_message("wax pixels above the pool: warm start %d, cold start %d\n", risen, in_cold);
    assert_int_equal(in_cold, 0);
    if (risen < 200)
        fail_msg("a warm start's first frame shows %d wax pixels above the pool", risen);
    assert_memory_equal(warm.rgb, again.rgb, (size_t)warm.w * warm.h * 3);
    free(cold.rgb);
    free(warm.rgb);
    free(again.rgb);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_every_theme),
        cmocka_unit_test(test_warm_start),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
