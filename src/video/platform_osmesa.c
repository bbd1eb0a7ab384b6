/* The headless video module: an OSMesa (llvmpipe) context rendering into a malloc'd RGBA
   buffer, for smoke tests, benchmarks and stills. No window, no events. */
#include "video.h"
#include "render.h"
#include "gl.h"
#include "lavalamp/error.h"

#include <GL/osmesa.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define OSM_MAX_SIDE 16384

struct lava_video {
    OSMesaContext ctx;
    unsigned char *buffer;    /* RGBA, width x height, rows as OSMESA_Y_UP says */
    int width, height;
    lava_render *render;
    char profile[32];
};

/* A 3.3 core context first; Mesa builds without core support get a compatibility one,
   which runs the same 3.3 shaders when its version is high enough. */
static OSMesaContext create_context(char *profile, size_t profile_size)
{
    const int core[] = {
        OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
        OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0
    };
    OSMesaContext c = OSMesaCreateContextAttribs(core, NULL);
    if (c) {
        snprintf(profile, profile_size, "core");
        return c;
    }
    const int compat[] = {
        OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 24, OSMESA_STENCIL_BITS, 0,
        OSMESA_ACCUM_BITS, 0, OSMESA_PROFILE, OSMESA_COMPAT_PROFILE, 0
    };
    c = OSMesaCreateContextAttribs(compat, NULL);
    if (c) {
        snprintf(profile, profile_size, "compatibility");
        return c;
    }
    c = OSMesaCreateContextExt(OSMESA_RGBA, 24, 0, 0, NULL);
    if (c)
        snprintf(profile, profile_size, "legacy");
    return c;
}

static void osm_close(lava_video *v)
{
    if (!v)
        return;
    if (v->ctx) {
        if (v->render) {
            OSMesaMakeCurrent(v->ctx, v->buffer, GL_UNSIGNED_BYTE, v->width, v->height);
            lava_render_destroy(v->render);
        }
        /* Unbinding first lets Mesa free the buffer's framebuffer with the context. */
        OSMesaMakeCurrent(NULL, NULL, GL_UNSIGNED_BYTE, 0, 0);
        OSMesaDestroyContext(v->ctx);
    }
    free(v->buffer);
    free(v);
}

static lava_video *osm_open(const lava_video_config *config, char *err, size_t err_size)
{
    int w = config ? config->width : 0, h = config ? config->height : 0;
    if (w <= 0 || h <= 0 || w > OSM_MAX_SIDE || h > OSM_MAX_SIDE) {
        lava_fail(err, err_size, "headless image size %dx%d is not in 1..%d", w, h,
                  OSM_MAX_SIDE);
        return NULL;
    }
    lava_video *v = calloc(1, sizeof *v);
    if (!v) {
        lava_fail(err, err_size, "out of memory");
        return NULL;
    }
    v->width = w;
    v->height = h;
    v->buffer = malloc((size_t)w * (size_t)h * 4);
    if (!v->buffer) {
        lava_fail(err, err_size, "out of memory for a %dx%d image", w, h);
        osm_close(v);
        return NULL;
    }
    v->ctx = create_context(v->profile, sizeof v->profile);
    if (!v->ctx) {
        lava_fail(err, err_size, "OSMesa could not create a GL context (tried 3.3 core, "
                  "compatibility and legacy)");
        osm_close(v);
        return NULL;
    }
    if (!OSMesaMakeCurrent(v->ctx, v->buffer, GL_UNSIGNED_BYTE, w, h)) {
        lava_fail(err, err_size, "OSMesaMakeCurrent failed for a %dx%d buffer", w, h);
        osm_close(v);
        return NULL;
    }
    char why[1024];
    v->render = lava_render_create(why, sizeof why);
    if (!v->render) {
        lava_fail(err, err_size, "headless GL (%s profile): %s", v->profile, why);
        osm_close(v);
        return NULL;
    }
    /* The buffer is ours and only the renderer draws into it: each frame need only copy
       what changed. */
    lava_render_keep_target(v->render, 1);
    return v;
}

static int osm_poll_event(lava_video *v, lava_event *e)
{
    (void)v;
    (void)e;
    return 0;
}

static void osm_get_size(lava_video *v, int *w, int *h)
{
    if (w)
        *w = v->width;
    if (h)
        *h = v->height;
}

static int osm_draw(lava_video *v, const lava_scene *scene, char *err, size_t err_size)
{
    if (!OSMesaMakeCurrent(v->ctx, v->buffer, GL_UNSIGNED_BYTE, v->width, v->height)) {
        lava_fail(err, err_size, "OSMesaMakeCurrent failed");
        return -1;
    }
    return lava_render_draw(v->render, scene, v->width, v->height, err, err_size);
}

/* Nothing to show: the image is read (osm_read_rgb, which waits for the drawing) only for
   the frames written out. Waiting here would also make OSMesa copy the whole image into
   the buffer every frame (2 MB at 600x900, 8% of a headless box2d frame) for nobody; the
   drawing itself goes on without it, a frame at a time, since each frame refills the
   buffers the last one drew from. */
static void osm_present(lava_video *v)
{
    (void)v;
}

static int osm_read_rgb(lava_video *v, unsigned char *rgb, int w, int h)
{
    if (!rgb || w != v->width || h != v->height)
        return -1;
    glFinish();
    GLint y_up = 1;
    OSMesaGetIntegerv(OSMESA_Y_UP, &y_up);
    for (int y = 0; y < h; y++) {
        /* OSMesa keeps row 0 at the bottom unless told otherwise; hand out the top first. */
        int src_row = y_up ? h - 1 - y : y;
        const unsigned char *src = v->buffer + (size_t)src_row * (size_t)w * 4;
        unsigned char *dst = rgb + (size_t)y * (size_t)w * 3;
        for (int x = 0; x < w; x++) {
            dst[x * 3] = src[x * 4];
            dst[x * 3 + 1] = src[x * 4 + 1];
            dst[x * 3 + 2] = src[x * 4 + 2];
        }
    }
    return 0;
}

static void osm_set_fullscreen(lava_video *v, int on)
{
    (void)v;
    (void)on;
}

static const char *osm_gl_info(lava_video *v)
{
    return lava_render_gl_info(v->render);
}

static void osm_time_next_frame(lava_video *v)
{
    lava_render_time_next_frame(v->render);
}

static int osm_stage_times(lava_video *v, double sums[LAVA_STAGE_COUNT])
{
    return lava_render_stage_times(v->render, sums);
}

/* LAVA_EXPORT (from lavalamp/backend.h): the module is built with -fvisibility=hidden. */
LAVA_EXPORT const lava_video_module lava_video_module_entry = {
    .abi = LAVA_VIDEO_ABI,
    .name = "osmesa",
    .open = osm_open,
    .poll_event = osm_poll_event,
    .get_size = osm_get_size,
    .draw = osm_draw,
    .present = osm_present,
    .read_rgb = osm_read_rgb,
    .set_fullscreen = osm_set_fullscreen,
    .gl_info = osm_gl_info,
    .close = osm_close,
    .time_next_frame = osm_time_next_frame,
    .stage_times = osm_stage_times,
};
