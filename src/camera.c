/* Orbit camera maths: look-at view, perspective projection and a framing search that finds
   the smallest distance at which the lamp's bounding cylinder fits inside the image margins. */
#include "camera.h"

#include <math.h>
#include <string.h>

#define CAM_MIN_ZOOM 0.3f   /* closest: 0.3 x the fitting distance */
#define CAM_MAX_ZOOM 4.0f   /* farthest: 4 x */

static float clampf(float v, float lo, float hi)
{
    if (!(v >= lo))         /* also catches NaN */
        return lo;
    return v > hi ? hi : v;
}

static float finite_or(float v, float fallback)
{
    return isfinite(v) ? v : fallback;
}

static void mul4(const float a[16], const float b[16], float out[16])
{
    float r[16];
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            float s = 0.0f;
            for (int k = 0; k < 4; k++)
                s += a[k * 4 + row] * b[c * 4 + k];
            r[c * 4 + row] = s;
        }
    memcpy(out, r, sizeof r);
}

/* Eye, view and projection for a given distance (the framing search calls this too). */
static void compute(const lava_camera *cam, float distance, float eye[3], float view[16],
                    float proj[16], float *z_near, float *z_far)
{
    float cp = cosf(cam->pitch), sp = sinf(cam->pitch);
    float cy = cosf(cam->yaw), sy = sinf(cam->yaw);
    /* Direction from the target to the eye; yaw 0 puts the eye on +z. */
    float back[3] = { cp * sy, sp, cp * cy };
    for (int i = 0; i < 3; i++)
        eye[i] = cam->target[i] + distance * back[i];

    /* Camera basis: forward f = -back, right = f x up(0,1,0) normalised, up = right x f.
       |pitch| <= 80 degrees keeps right well defined. */
    float f[3] = { -back[0], -back[1], -back[2] };
    float rx = -f[2], rz = f[0];
    float rl = sqrtf(rx * rx + rz * rz);
    if (rl < 1e-6f) { rx = 1.0f; rz = 0.0f; rl = 1.0f; }
    float r[3] = { rx / rl, 0.0f, rz / rl };
    float u[3] = { r[1] * f[2] - r[2] * f[1], r[2] * f[0] - r[0] * f[2],
                   r[0] * f[1] - r[1] * f[0] };
    float v[16] = {
        r[0], u[0], -f[0], 0.0f,
        r[1], u[1], -f[1], 0.0f,
        r[2], u[2], -f[2], 0.0f,
        -(r[0] * eye[0] + r[1] * eye[1] + r[2] * eye[2]),
        -(u[0] * eye[0] + u[1] * eye[1] + u[2] * eye[2]),
        (f[0] * eye[0] + f[1] * eye[1] + f[2] * eye[2]),
        1.0f
    };
    memcpy(view, v, sizeof v);

    /* Near and far keep the whole lamp and a wide table in view at any zoom. */
    float extent = (cam->y_top - cam->y_bottom) + 2.0f * cam->radius;
    float n = clampf(0.02f * distance, 0.05f, 1e5f);
    float fa = distance * 10.0f + extent * 10.0f + 100.0f;
    float aspect = cam->height > 0 ? (float)cam->width / (float)cam->height : 1.0f;
    aspect = clampf(aspect, 1e-3f, 1e3f);
    float t = 1.0f / tanf(cam->fov_y * 0.5f);
    float p[16] = {
        t / aspect, 0.0f, 0.0f, 0.0f,
        0.0f, t, 0.0f, 0.0f,
        0.0f, 0.0f, (fa + n) / (n - fa), -1.0f,
        0.0f, 0.0f, 2.0f * fa * n / (n - fa), 0.0f
    };
    memcpy(proj, p, sizeof p);
    *z_near = n;
    *z_far = fa;
}

/* 1 if every sample of the lamp's bounding cylinder lands inside the margins at `distance`. */
static int fits(const lava_camera *cam, float distance)
{
    float eye[3], view[16], proj[16], n, f, vp[16];
    compute(cam, distance, eye, view, proj, &n, &f);
    mul4(proj, view, vp);
    const float limit = 1.0f - 2.0f * LAVA_CAMERA_MARGIN;
    const int rings = 9, around = 32;
    for (int i = 0; i < rings; i++) {
        float y = cam->y_bottom + (cam->y_top - cam->y_bottom) * (float)i / (rings - 1);
        for (int j = 0; j < around; j++) {
            float a = 6.2831853f * (float)j / around;
            float p[3] = { cam->radius * sinf(a), y, cam->radius * cosf(a) };
            float cx = vp[0] * p[0] + vp[4] * p[1] + vp[8] * p[2] + vp[12];
            float cyy = vp[1] * p[0] + vp[5] * p[1] + vp[9] * p[2] + vp[13];
            float cw = vp[3] * p[0] + vp[7] * p[1] + vp[11] * p[2] + vp[15];
            if (cw <= n)
                return 0;
            if (fabsf(cx / cw) > limit || fabsf(cyy / cw) > limit)
                return 0;
        }
    }
    return 1;
}

static void fit(lava_camera *cam)
{
    /* Bisection: moving away only shrinks the lamp's image, so "fits" is monotonic. */
    float half = 0.5f * (cam->y_top - cam->y_bottom);
    float lo = cam->radius + 0.1f, hi = 4.0f * (half + cam->radius) + 10.0f;
    for (int i = 0; i < 60 && !fits(cam, hi); i++)
        hi *= 2.0f;
    for (int i = 0; i < 40; i++) {
        float mid = 0.5f * (lo + hi);
        if (fits(cam, mid))
            hi = mid;
        else
            lo = mid;
    }
    cam->fit_distance = hi;
    cam->min_distance = fmaxf(CAM_MIN_ZOOM * hi, 1.2f * cam->radius + 0.5f);
    if (cam->min_distance > hi)
        cam->min_distance = hi;
    cam->max_distance = CAM_MAX_ZOOM * hi;
}

void lava_camera_update(lava_camera *cam)
{
    cam->pitch = clampf(finite_or(cam->pitch, 0.0f), -LAVA_CAMERA_MAX_PITCH,
                        LAVA_CAMERA_MAX_PITCH);
    cam->yaw = finite_or(cam->yaw, 0.0f);
    cam->yaw = fmodf(cam->yaw, 6.2831853f); /* stays precise after many turns */
    cam->distance = clampf(finite_or(cam->distance, cam->fit_distance), cam->min_distance,
                           cam->max_distance);
    compute(cam, cam->distance, cam->eye, cam->view, cam->projection, &cam->z_near,
            &cam->z_far);
}

void lava_camera_init(lava_camera *cam, float y_bottom, float y_top, float radius,
                      int width, int height)
{
    memset(cam, 0, sizeof *cam);
    y_bottom = finite_or(y_bottom, 0.0f);
    y_top = finite_or(y_top, 1.0f);
    if (y_top < y_bottom) {
        float t = y_top; y_top = y_bottom; y_bottom = t;
    }
    if (y_top - y_bottom < 1e-3f)
        y_top = y_bottom + 1e-3f;
    cam->y_bottom = y_bottom;
    cam->y_top = y_top;
    cam->radius = clampf(finite_or(radius, 1.0f), 1e-3f, 1e5f);
    cam->target[1] = 0.5f * (y_bottom + y_top);
    cam->fov_y = LAVA_CAMERA_FOV_Y;
    cam->width = width > 0 ? width : 1;
    cam->height = height > 0 ? height : 1;
    lava_camera_reset(cam);
}

void lava_camera_reset(lava_camera *cam)
{
    cam->yaw = 0.0f;
    cam->pitch = LAVA_CAMERA_DEFAULT_PITCH;
    fit(cam);
    cam->distance = cam->fit_distance;
    lava_camera_update(cam);
}

void lava_camera_set_viewport(lava_camera *cam, int width, int height)
{
    float zoom = cam->fit_distance > 0.0f ? cam->distance / cam->fit_distance : 1.0f;
    cam->width = width > 0 ? width : 1;
    cam->height = height > 0 ? height : 1;
    /* The fit depends on pitch; framing uses the default pitch so that orbiting never
       changes the zoom limits under the user. */
    float pitch = cam->pitch;
    cam->pitch = LAVA_CAMERA_DEFAULT_PITCH;
    fit(cam);
    cam->pitch = pitch;
    cam->distance = zoom * cam->fit_distance;
    lava_camera_update(cam);
}

void lava_camera_orbit(lava_camera *cam, float dyaw, float dpitch)
{
    cam->yaw += finite_or(dyaw, 0.0f);
    cam->pitch += finite_or(dpitch, 0.0f);
    lava_camera_update(cam);
}

void lava_camera_set_angles(lava_camera *cam, float yaw, float pitch)
{
    cam->yaw = yaw;
    cam->pitch = pitch;
    lava_camera_update(cam);
}

void lava_camera_zoom(lava_camera *cam, float factor)
{
    if (!isfinite(factor) || factor <= 0.0f)
        return;
    cam->distance *= factor;
    lava_camera_update(cam);
}

int lava_camera_project(const lava_camera *cam, const float world[3], int width, int height,
                        float *px, float *py)
{
    float vp[16];
    mul4(cam->projection, cam->view, vp);
    const float *p = world;
    float cx = vp[0] * p[0] + vp[4] * p[1] + vp[8] * p[2] + vp[12];
    float cy = vp[1] * p[0] + vp[5] * p[1] + vp[9] * p[2] + vp[13];
    float cw = vp[3] * p[0] + vp[7] * p[1] + vp[11] * p[2] + vp[15];
    if (!(cw > 1e-6f))
        return -1;
    float nx = cx / cw, ny = cy / cw;
    if (px)
        *px = (nx * 0.5f + 0.5f) * (float)width;
    if (py)
        *py = (0.5f - ny * 0.5f) * (float)height;
    return 0;
}
