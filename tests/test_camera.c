/* Tests for the orbit camera: the default framing shows the whole lamp with margin in portrait
   and landscape viewports, the axis stays centred, and angles and zoom stay in bounds. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "camera.h"

/* A typical lamp: base from -12, glass to 40, cap to 46, widest 8 cm. */
#define Y_BOTTOM -12.0f
#define Y_TOP 46.0f
#define RADIUS 8.0f

typedef struct extent { float x0, x1, y0, y1; } extent;

/* Pixel bounding box of the lamp's bounding cylinder, sampled densely. */
static extent lamp_extent(const lava_camera *cam, int w, int h)
{
    extent e = { 1e9f, -1e9f, 1e9f, -1e9f };
    for (int i = 0; i <= 16; i++) {
        float y = Y_BOTTOM + (Y_TOP - Y_BOTTOM) * (float)i / 16.0f;
        for (int j = 0; j < 64; j++) {
            float a = 6.2831853f * (float)j / 64.0f;
            float p[3] = { RADIUS * sinf(a), y, RADIUS * cosf(a) };
            float px, py;
            assert_int_equal(lava_camera_project(cam, p, w, h, &px, &py), 0);
            e.x0 = fminf(e.x0, px);
            e.x1 = fmaxf(e.x1, px);
            e.y0 = fminf(e.y0, py);
            e.y1 = fmaxf(e.y1, py);
        }
    }
    return e;
}

static void check_framing(int w, int h)
{
    lava_camera cam;
    lava_camera_init(&cam, Y_BOTTOM, Y_TOP, RADIUS, w, h);

    /* The axis projects to the horizontal centre at every height. */
    for (float y = Y_BOTTOM; y <= Y_TOP; y += 2.0f) {
        float p[3] = { 0.0f, y, 0.0f }, px, py;
        assert_int_equal(lava_camera_project(&cam, p, w, h, &px, &py), 0);
        assert_true(fabsf(px - 0.5f * (float)w) < 0.01f);
    }
    /* Cap top above base bottom (row 0 is the top), both inside with margin. */
    float top[3] = { 0.0f, Y_TOP, 0.0f }, bottom[3] = { 0.0f, Y_BOTTOM, 0.0f };
    float tx, ty, bx, by;
    assert_int_equal(lava_camera_project(&cam, top, w, h, &tx, &ty), 0);
    assert_int_equal(lava_camera_project(&cam, bottom, w, h, &bx, &by), 0);
    assert_true(ty < by);

    extent e = lamp_extent(&cam, w, h);
    float mx = 0.05f * (float)w, my = 0.05f * (float)h;
    assert_true(e.x0 >= mx && e.x1 <= (float)w - mx);
    assert_true(e.y0 >= my && e.y1 <= (float)h - my);
    /* ... and the lamp is not a speck: it fills the constraining direction. */
    float fill = fmaxf((e.x1 - e.x0) / (float)w, (e.y1 - e.y0) / (float)h);
    assert_true(fill > 0.8f);
}

static void test_framing_portrait(void **state)
{
    (void)state;
    check_framing(256, 512);
}

static void test_framing_landscape(void **state)
{
    (void)state;
    check_framing(1920, 1080);
}

static void test_framing_extreme_aspects(void **state)
{
    (void)state;
    check_framing(64, 1000);   /* a thin strip: width decides */
    check_framing(2000, 100);  /* a letterbox: height decides */
    check_framing(1, 1);
}

static void test_viewport_change_keeps_zoom(void **state)
{
    (void)state;
    lava_camera cam;
    lava_camera_init(&cam, Y_BOTTOM, Y_TOP, RADIUS, 1920, 1080);
    lava_camera_zoom(&cam, 1.5f);
    float ratio = cam.distance / cam.fit_distance;
    lava_camera_set_viewport(&cam, 256, 512);
    assert_true(fabsf(cam.distance / cam.fit_distance - ratio) < 1e-4f);
    /* After a reset the new viewport is framed properly. */
    lava_camera_reset(&cam);
    extent e = lamp_extent(&cam, 256, 512);
    assert_true(e.x0 >= 12.8f && e.x1 <= 243.2f && e.y0 >= 25.6f && e.y1 <= 486.4f);
}

static void test_zoom_bounds(void **state)
{
    (void)state;
    lava_camera cam;
    lava_camera_init(&cam, Y_BOTTOM, Y_TOP, RADIUS, 800, 600);
    float fit = cam.distance;
    assert_true(cam.min_distance < fit && fit < cam.max_distance);
    assert_true(cam.min_distance > RADIUS);
    lava_camera_zoom(&cam, 0.8f);
    assert_true(fabsf(cam.distance - 0.8f * fit) < 1e-3f * fit);
    lava_camera_zoom(&cam, 1e-6f);
    assert_true(cam.distance == cam.min_distance);
    lava_camera_zoom(&cam, 1e6f);
    assert_true(cam.distance == cam.max_distance);
    float d = cam.distance;
    lava_camera_zoom(&cam, NAN);
    lava_camera_zoom(&cam, -2.0f);
    lava_camera_zoom(&cam, 0.0f);
    assert_true(cam.distance == d);
    /* The eye really is `distance` from the target. */
    float dx = cam.eye[0] - cam.target[0], dy = cam.eye[1] - cam.target[1],
          dz = cam.eye[2] - cam.target[2];
    assert_true(fabsf(sqrtf(dx * dx + dy * dy + dz * dz) - d) < 1e-3f * d);
    /* Zooming in makes the lamp bigger on screen. */
    lava_camera_reset(&cam);
    extent e0 = lamp_extent(&cam, 800, 600);
    lava_camera_zoom(&cam, 0.7f);
    float p[3] = { 0.0f, Y_TOP, 0.0f }, px, py;
    assert_int_equal(lava_camera_project(&cam, p, 800, 600, &px, &py), 0);
    assert_true(py < e0.y0);
}

static void test_orbit(void **state)
{
    (void)state;
    lava_camera cam;
    lava_camera_init(&cam, Y_BOTTOM, Y_TOP, RADIUS, 640, 480);
    lava_camera_orbit(&cam, 0.0f, 10.0f);
    assert_true(fabsf(cam.pitch - LAVA_CAMERA_MAX_PITCH) < 1e-6f);
    lava_camera_orbit(&cam, 0.0f, -20.0f);
    assert_true(fabsf(cam.pitch + LAVA_CAMERA_MAX_PITCH) < 1e-6f);
    lava_camera_orbit(&cam, NAN, INFINITY);
    assert_true(isfinite(cam.yaw) && isfinite(cam.pitch));
    for (int i = 0; i < 16; i++)
        assert_true(isfinite(cam.view[i]) && isfinite(cam.projection[i]));

    /* A quarter turn brings the +x side of the lamp from the right edge to the front. */
    lava_camera_set_angles(&cam, 0.0f, 0.0f);
    float side[3] = { RADIUS, 10.0f, 0.0f }, px0, py0, px1, py1;
    assert_int_equal(lava_camera_project(&cam, side, 640, 480, &px0, &py0), 0);
    assert_true(px0 > 330.0f);
    lava_camera_orbit(&cam, 1.5707963f, 0.0f);
    assert_int_equal(lava_camera_project(&cam, side, 640, 480, &px1, &py1), 0);
    assert_true(fabsf(px1 - 320.0f) < 0.01f);
    float axis[3] = { 0.0f, 30.0f, 0.0f };
    assert_int_equal(lava_camera_project(&cam, axis, 640, 480, &px1, &py1), 0);
    assert_true(fabsf(px1 - 320.0f) < 0.01f);

    /* The view matrix maps the eye to the origin; points behind the eye do not project. */
    float e[3] = { cam.eye[0], cam.eye[1], cam.eye[2] };
    for (int r = 0; r < 3; r++) {
        float v = cam.view[r] * e[0] + cam.view[4 + r] * e[1] + cam.view[8 + r] * e[2] +
                  cam.view[12 + r];
        assert_true(fabsf(v) < 1e-3f);
    }
    float behind[3] = { 2.0f * cam.eye[0] - cam.target[0], 2.0f * cam.eye[1] - cam.target[1],
                        2.0f * cam.eye[2] - cam.target[2] };
    assert_int_equal(lava_camera_project(&cam, behind, 640, 480, &px1, &py1), -1);
}

static void test_bad_lamp_bounds(void **state)
{
    (void)state;
    lava_camera cam;
    lava_camera_init(&cam, NAN, -INFINITY, -3.0f, 0, -5);
    assert_true(isfinite(cam.distance) && cam.distance > 0.0f);
    for (int i = 0; i < 16; i++)
        assert_true(isfinite(cam.view[i]) && isfinite(cam.projection[i]));
    lava_camera_init(&cam, 50.0f, 10.0f, 4.0f, 300, 300); /* upside down: swapped */
    assert_true(cam.y_bottom == 10.0f && cam.y_top == 50.0f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_framing_portrait),
        cmocka_unit_test(test_framing_landscape),
        cmocka_unit_test(test_framing_extreme_aspects),
        cmocka_unit_test(test_viewport_change_keeps_zoom),
        cmocka_unit_test(test_zoom_bounds),
        cmocka_unit_test(test_orbit),
        cmocka_unit_test(test_bad_lamp_bounds),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
