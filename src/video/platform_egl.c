/* The headless video module on EGL: a surfaceless context (Mesa's EGL_MESA_platform_surfaceless,
   no display of any kind) drawing into a framebuffer of its own. Mesa removed OSMesa in 25.1
   and keeps EGL, so this is the headless path where OSMesa is gone; the same renderer, built
   against GLEW, whose pointers load from an EGL context (glewInit's "no GLX display" is
   expected there: ../shared/PLATFORM-NOTES.md). */
#include "video.h"
#include "render.h"
#include "gl.h"
#include "lavalamp/error.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define EGL_MAX_SIDE 16384

struct lava_video {
    EGLDisplay display;
    EGLContext ctx;
    GLuint fbo, colour_rb, depth_rb;
    int width, height;
    lava_render *render;
    char profile[32];
};

/* The surfaceless platform's display: EGL_DEFAULT_DISPLAY would look for a window system. */
static EGLDisplay surfaceless_display(char *err, size_t err_size)
{
    const char *client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
    if (!client || !strstr(client, "EGL_MESA_platform_surfaceless")) {
        lava_fail(err, err_size, "EGL has no surfaceless platform (EGL_MESA_platform_surfaceless)");
        return EGL_NO_DISPLAY;
    }
    PFNEGLGETPLATFORMDISPLAYEXTPROC get_display =
        (PFNEGLGETPLATFORMDISPLAYEXTPROC)eglGetProcAddress("eglGetPlatformDisplayEXT");
    EGLDisplay d = get_display ? get_display(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY,
                                             NULL)
                               : EGL_NO_DISPLAY;
    if (d == EGL_NO_DISPLAY || !eglInitialize(d, NULL, NULL)) {
        lava_fail(err, err_size, "EGL: the surfaceless display would not start (error 0x%x)",
                  (unsigned)eglGetError());
        return EGL_NO_DISPLAY;
    }
    return d;
}

/* A 3.3 core context first, then a compatibility one (Mesa's runs the same shaders). */
static EGLContext create_context(EGLDisplay d, char *profile, size_t profile_size)
{
    if (!eglBindAPI(EGL_OPENGL_API))
        return EGL_NO_CONTEXT;
    const EGLint core[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                           EGL_CONTEXT_OPENGL_PROFILE_MASK,
                           EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    EGLContext c = eglCreateContext(d, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, core);
    if (c != EGL_NO_CONTEXT) {
        snprintf(profile, profile_size, "core");
        return c;
    }
    c = eglCreateContext(d, EGL_NO_CONFIG_KHR, EGL_NO_CONTEXT, NULL);
    if (c != EGL_NO_CONTEXT)
        snprintf(profile, profile_size, "compatibility");
    return c;
}

static void egl_close(lava_video *v)
{
    if (!v)
        return;
    if (v->ctx != EGL_NO_CONTEXT && v->ctx) {
        eglMakeCurrent(v->display, EGL_NO_SURFACE, EGL_NO_SURFACE, v->ctx);
        if (v->render)
            lava_render_destroy(v->render);
        if (v->fbo) {
            glDeleteFramebuffers(1, &v->fbo);
            glDeleteRenderbuffers(1, &v->colour_rb);
            glDeleteRenderbuffers(1, &v->depth_rb);
        }
        eglMakeCurrent(v->display, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
        eglDestroyContext(v->display, v->ctx);
    }
    if (v->display != EGL_NO_DISPLAY && v->display)
        eglTerminate(v->display);
    free(v);
}

/* The image's framebuffer: colour and depth at the image's size. */
static int make_target(lava_video *v, char *err, size_t err_size)
{
    glGenFramebuffers(1, &v->fbo);
    glGenRenderbuffers(1, &v->colour_rb);
    glGenRenderbuffers(1, &v->depth_rb);
    glBindRenderbuffer(GL_RENDERBUFFER, v->colour_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, v->width, v->height);
    glBindRenderbuffer(GL_RENDERBUFFER, v->depth_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, v->width, v->height);
    glBindRenderbuffer(GL_RENDERBUFFER, 0);
    glBindFramebuffer(GL_FRAMEBUFFER, v->fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                              v->colour_rb);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, v->depth_rb);
    if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
        lava_fail(err, err_size, "EGL: a %dx%d framebuffer is incomplete", v->width, v->height);
        return -1;
    }
    return 0;
}

static lava_video *egl_open(const lava_video_config *config, char *err, size_t err_size)
{
    int w = config ? config->width : 0, h = config ? config->height : 0;
    if (w <= 0 || h <= 0 || w > EGL_MAX_SIDE || h > EGL_MAX_SIDE) {
        lava_fail(err, err_size, "headless image size %dx%d is not in 1..%d", w, h,
                  EGL_MAX_SIDE);
        return NULL;
    }
    lava_video *v = calloc(1, sizeof *v);
    if (!v) {
        lava_fail(err, err_size, "out of memory");
        return NULL;
    }
    v->width = w;
    v->height = h;
    v->display = surfaceless_display(err, err_size);
    if (v->display == EGL_NO_DISPLAY) {
        egl_close(v);
        return NULL;
    }
    v->ctx = create_context(v->display, v->profile, sizeof v->profile);
    if (v->ctx == EGL_NO_CONTEXT) {
        lava_fail(err, err_size, "EGL could not create a GL context (tried 3.3 core and "
                  "compatibility; error 0x%x)", (unsigned)eglGetError());
        egl_close(v);
        return NULL;
    }
    if (!eglMakeCurrent(v->display, EGL_NO_SURFACE, EGL_NO_SURFACE, v->ctx)) {
        lava_fail(err, err_size, "EGL: the context would not become current (error 0x%x)",
                  (unsigned)eglGetError());
        egl_close(v);
        return NULL;
    }
    glewExperimental = GL_TRUE;
    GLenum glew = glewInit();
    if (glew != GLEW_OK && glew != GLEW_ERROR_NO_GLX_DISPLAY) {
        lava_fail(err, err_size, "EGL: GLEW could not load GL: %s",
                  (const char *)glewGetErrorString(glew));
        egl_close(v);
        return NULL;
    }
    while (glGetError() != GL_NO_ERROR)
        ;
    if (make_target(v, err, err_size) != 0) {
        egl_close(v);
        return NULL;
    }
    char why[1024];
    v->render = lava_render_create(why, sizeof why);
    if (!v->render) {
        lava_fail(err, err_size, "headless GL on EGL (%s profile): %s", v->profile, why);
        egl_close(v);
        return NULL;
    }
    /* The framebuffer is ours and only the renderer draws into it. */
    lava_render_keep_target(v->render, 1);
    return v;
}

static int egl_poll_event(lava_video *v, lava_event *e)
{
    (void)v;
    (void)e;
    return 0;
}

static void egl_get_size(lava_video *v, int *w, int *h)
{
    if (w)
        *w = v->width;
    if (h)
        *h = v->height;
}

static int egl_draw(lava_video *v, const lava_scene *scene, char *err, size_t err_size)
{
    if (!eglMakeCurrent(v->display, EGL_NO_SURFACE, EGL_NO_SURFACE, v->ctx)) {
        lava_fail(err, err_size, "EGL: eglMakeCurrent failed (error 0x%x)",
                  (unsigned)eglGetError());
        return -1;
    }
    glBindFramebuffer(GL_FRAMEBUFFER, v->fbo);
    return lava_render_draw(v->render, scene, v->width, v->height, err, err_size);
}

/* Nothing to show; the image is read for the frames written out. */
static void egl_present(lava_video *v)
{
    (void)v;
}

/* The renderer keeps the frame it composed; reading it back waits for the drawing. */
static int egl_read_rgb(lava_video *v, unsigned char *rgb, int w, int h)
{
    if (!rgb || w != v->width || h != v->height)
        return -1;
    return lava_render_read_rgb(v->render, rgb, w, h);
}

static void egl_set_fullscreen(lava_video *v, int on)
{
    (void)v;
    (void)on;
}

static const char *egl_gl_info(lava_video *v)
{
    return lava_render_gl_info(v->render);
}

static void egl_time_next_frame(lava_video *v)
{
    lava_render_time_next_frame(v->render);
}

static int egl_stage_times(lava_video *v, double sums[LAVA_STAGE_COUNT])
{
    return lava_render_stage_times(v->render, sums);
}

LAVA_EXPORT const lava_video_module lava_video_module_entry = {
    .abi = LAVA_VIDEO_ABI,
    .name = "egl",
    .open = egl_open,
    .poll_event = egl_poll_event,
    .get_size = egl_get_size,
    .draw = egl_draw,
    .present = egl_present,
    .read_rgb = egl_read_rgb,
    .set_fullscreen = egl_set_fullscreen,
    .gl_info = egl_gl_info,
    .close = egl_close,
    .time_next_frame = egl_time_next_frame,
    .stage_times = egl_stage_times,
};
