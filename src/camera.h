/* The orbit camera: always looks at the lamp's centre from a yaw/pitch direction and a
   distance (zoom), with a perspective projection whose aspect follows the viewport. */
#ifndef LAVA_CAMERA_H
#define LAVA_CAMERA_H

#define LAVA_CAMERA_MAX_PITCH 1.3962634f  /* 80 degrees, in radians */
#define LAVA_CAMERA_DEFAULT_PITCH 0.13962634f /* 8 degrees: slightly above, sees the base top */
#define LAVA_CAMERA_FOV_Y 0.61086524f     /* 35 degrees vertical field of view */
#define LAVA_CAMERA_MARGIN 0.06f          /* fraction of the image kept free at each edge */

typedef struct lava_camera {
    /* What it frames: the lamp as a cylinder around the y axis. */
    float y_bottom, y_top, radius;
    float target[3];          /* the lamp's centre on its axis */

    float yaw, pitch;         /* radians; yaw 0 looks along -z, pitch > 0 looks down */
    float distance;           /* eye to target, cm */
    float fit_distance;       /* the default framing's distance */
    float min_distance, max_distance;
    float fov_y;              /* radians */
    int width, height;        /* viewport, pixels */

    /* Derived by lava_camera_update (all the setters call it). */
    float view[16], projection[16]; /* column-major, as in lava_scene */
    float eye[3];
    float z_near, z_far;
} lava_camera;

/* Frames a lamp spanning y_bottom..y_top with outline radius `radius` in a width x height
   viewport: default yaw and pitch, and the smallest distance that shows the whole lamp with
   LAVA_CAMERA_MARGIN to spare on every side, whatever the aspect ratio. */
void lava_camera_init(lava_camera *cam, float y_bottom, float y_top, float radius,
                      int width, int height);

/* Re-frames for a new viewport size, keeping yaw and pitch and the zoom relative to the fit. */
void lava_camera_set_viewport(lava_camera *cam, int width, int height);

/* Turns the camera around the lamp (radians); pitch is clamped to +-80 degrees. */
void lava_camera_orbit(lava_camera *cam, float dyaw, float dpitch);

/* Sets yaw and pitch directly (radians, pitch clamped). */
void lava_camera_set_angles(lava_camera *cam, float yaw, float pitch);

/* Multiplies the distance by factor (< 1 zooms in), clamped to [min, max]_distance. */
void lava_camera_zoom(lava_camera *cam, float factor);

/* Back to the default framing for the current viewport. */
void lava_camera_reset(lava_camera *cam);

/* Recomputes eye, view and projection from the fields (call after editing them). */
void lava_camera_update(lava_camera *cam);

/* Pixel coordinates of a world point in a width x height image, x right and y down (row 0
   at the top; pixel (i, j) covers [i, i+1) x [j, j+1)). Returns 0, or -1 if the point is
   behind the eye (px, py are then left alone). */
int lava_camera_project(const lava_camera *cam, const float world[3], int width, int height,
                        float *px, float *py);

#endif
