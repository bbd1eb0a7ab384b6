/* The session (src/session.c) is the one way to open a lamp and make a frame: the bench's frame
   (bench/scene.c) drawn by the renderer is, byte for byte, the program's headless frame, in
   the look with the most light in it (each of the program's frames drawn over the last). */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <dlfcn.h>
#include <stdio.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "app.h"
#include "../bench/bench.h"
#include "image.h"
#include "params.h"
#include "session.h"
#include "stepper.h"
#include "video/video.h"

#define VIDEO_MODULE LAVA_TEST_BUILD_DIR "/video/osmesa.so"
#define SEED 3
#define FRAMES 45             /* 1.5 simulated seconds: blobs move, the surface blends */

/* The bench hands finished accuracy runs their next job between simulated seconds; this test
   runs none. */
void bench_poll(void) {}

/* The program's last frame of a headless run, as its PNG holds it. */
static unsigned char *program_frame(const char *backend, const char *png)
{
    char seed[16], frames[16], size[32];
    snprintf(seed, sizeof seed, "%d", SEED);
    snprintf(frames, sizeof frames, "%d", FRAMES);
    snprintf(size, sizeof size, "%dx%d", BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT);
    char *argv[] = {"lavalamp", "--headless", "--backend", (char *)backend, "--seed", seed,
                    "--frames", frames, "--size", size, "--output", (char *)png, "--look", "full",
                    NULL};
    assert_int_equal(lava_app_main((int)(sizeof argv / sizeof argv[0]) - 1, argv), 0);
    unsigned char *rgb = NULL;
    int w = 0, h = 0;
    char err[4096];
    assert_int_equal(lava_image_read_png(png, &rgb, &w, &h, err, sizeof err), 0);
    assert_int_equal(w, BENCH_FRAME_WIDTH);
    assert_int_equal(h, BENCH_FRAME_HEIGHT);
    return rgb;
}

/* The bench's frames of the same lamp, stepped as the program steps a headless run, the last
   one drawn by the program's renderer. */
static unsigned char *bench_frame(const char *backend)
{
    lava_session s;
    char err[8192];
    if (bench_scene_open(&s, backend, LAVA_QUALITY_BACKEND_DEFAULT, NULL, 0, SEED, err,
                         sizeof err) != 0)
        fail_msg("%s", err);
    lava_stepper stepper;
    lava_stepper_init(&stepper, LAVA_PHYSICS_STEP, LAVA_MAX_FRAME_TIME,
                      LAVA_MAX_STEPS_PER_FRAME);
    bench_view view;
    bench_view_init(&s, &view);
    for (int f = 1; f <= FRAMES; f++) {
        int steps = lava_stepper_advance_simulated(&stepper, 1.0 / BENCH_FRAME_RATE);
        for (int i = 0; i < steps; i++)
            lava_session_step(&s, stepper.step);
        bench_scene_frame(&s, &view);
    }
    lava_scene scene;
    lava_session_scene(&s, &view.camera, &s.wax,
                       lava_session_cell_pixels(&s, &view.demand, &view.camera,
                                                BENCH_FRAME_HEIGHT), &scene);
    lava_lamp_light light = {0};
    lava_session_scene_look(&s, LAVA_LOOK_FULL, &light, &scene);
    scene.points = s.frame.points;
    scene.point_count = s.frame.point_count;
    scene.lines = s.frame.lines;
    scene.line_count = s.frame.line_count;
    scene.boxes = s.frame.boxes;
    scene.box_count = s.frame.box_count;

    void *h = dlopen(VIDEO_MODULE, RTLD_NOW | RTLD_LOCAL);
    if (!h)
        fail_msg("%s", dlerror());
    const lava_video_module *vm = dlsym(h, LAVA_VIDEO_SYMBOL);
    assert_non_null(vm);
    assert_int_equal(vm->abi, LAVA_VIDEO_ABI);
    lava_video_config vc = {.width = BENCH_FRAME_WIDTH, .height = BENCH_FRAME_HEIGHT};
    lava_video *video = vm->open(&vc, err, sizeof err);
    if (!video)
        fail_msg("%s", err);
    unsigned char *rgb = malloc((size_t)BENCH_FRAME_WIDTH * BENCH_FRAME_HEIGHT * 3);
    assert_non_null(rgb);
    assert_int_equal(vm->draw(video, &scene, err, sizeof err), 0);
    vm->present(video);
    assert_int_equal(vm->read_rgb(video, rgb, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT), 0);
    vm->close(video);
    lava_lamp_light_free(&light);
    /* Kept mapped, as the program keeps it: GL drivers are not written to be unloaded. */
    bench_scene_close(&s);
    return rgb;
}

static void check_backend(const char *backend)
{
    char png[] = "/tmp/lavalamp-session-XXXXXX.png";
    int fd = mkstemps(png, 4);
    assert_true(fd >= 0);
    close(fd);
    unsigned char *program = program_frame(backend, png);
    unlink(png);
    unsigned char *bench = bench_frame(backend);
    size_t n = (size_t)BENCH_FRAME_WIDTH * BENCH_FRAME_HEIGHT * 3, differ = 0;
    for (size_t i = 0; i < n; i++)
        differ += program[i] != bench[i];
    if (differ)
        fail_msg("%s: the bench's frame differs from the program's in %zu of %zu bytes", backend,
                 differ, n);
    free(program);
    free(bench);
}

/* The amount of wax a backend starts with, given --amount (0: none) and --set (NULL: none). */
static double amount_of(const char *backend, double amount, const char *set_value,
                        char key[32])
{
    lava_setting set = {0};
    lava_session_config c = {.quality = LAVA_QUALITY_BACKEND_DEFAULT, .seed = 1,
                             .amount = amount};
    lava_session s;
    char err[8192];
    lava_session_init(&s, &c);
    if (lava_session_load_theme(&s, "astro", err, sizeof err) != 0 ||
        lava_session_load_backend(&s, backend, err, sizeof err) != 0)
        fail_msg("%s", err);
    int i = lava_params_role_index(s.backend, LAVA_ROLE_AMOUNT);
    assert_true(i >= 0);
    snprintf(key, 32, "%s", s.backend->params[i].key); /* the table goes with the plugin */
    if (set_value) {
        snprintf(set.key, sizeof set.key, "%s", key);
        snprintf(set.value, sizeof set.value, "%s", set_value);
        snprintf(set.origin, sizeof set.origin, "--set");
        s.config.sets = &set;
        s.config.set_count = 1;
    }
    if (lava_session_start(&s, err, sizeof err) != 0)
        fail_msg("%s: %s", backend, err);
    double v = s.values.backend[i];
    lava_session_close(&s);
    return v;
}

/* --amount means the same for every backend: half or twice the level's own amount of wax,
   clamped to the backend's range; an explicit --set of that parameter wins. */
static void test_amount(void **state)
{
    (void)state;
    const char *backends[] = {"particles", "mesh", "box2d"};
    for (int b = 0; b < 3; b++) {
        char key[32];
        double base = amount_of(backends[b], 0.0, NULL, key);
        double half = amount_of(backends[b], 0.5, NULL, key);
        double twice = amount_of(backends[b], 2.0, NULL, key);
        if (half != round(base * 0.5) || twice != round(base * 2.0))
            fail_msg("%s %s: %g, x0.5 %g, x2 %g", backends[b], key, base, half, twice);
        assert_true(twice > base);
        assert_true(amount_of(backends[b], 2.0, "7", key) == 7.0);
        printf("%s %s: %g, --amount 0.5: %g, 2: %g\n", backends[b], key, base, half, twice);
    }
}

static void test_particles(void **state) { (void)state; check_backend("particles"); }
static void test_mesh(void **state) { (void)state; check_backend("mesh"); }
static void test_box2d(void **state) { (void)state; check_backend("box2d"); }

int main(void)
{
    /* The themes and backends of this tree, whatever is installed on the machine. */
    char home[] = "/tmp/lavalamp-session-home-XXXXXX";
    if (!mkdtemp(home))
        return 1;
    setenv("HOME", home, 1);
    setenv("XDG_CONFIG_HOME", home, 1);
    setenv("XDG_DATA_HOME", home, 1);
    setenv("XDG_DATA_DIRS", home, 1);
    unsetenv("LAVALAMP_BACKEND_PATH");
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_amount),
        cmocka_unit_test(test_particles),
        cmocka_unit_test(test_mesh),
        cmocka_unit_test(test_box2d),
    };
    int failed = cmocka_run_group_tests(tests, NULL, NULL);
    rmdir(home);
    return failed;
}
