/* The windowed video module: an SDL2 window with a GL context (3.3 core, else the default
   compatibility one), GLEW for the entry points, and SDL events turned into lava_events. */
#include "video.h"
#include "render.h"
#include "gl.h"

#include <SDL.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct lava_video {
    SDL_Window *window;
    SDL_GLContext gl;
    lava_render *render;
    /* Frames are drawn into this framebuffer and blitted to the window on present, so that
       read_rgb finds the last frame even after the swap (the front buffer cannot be read
       back everywhere). fbo == 0 when it could not be made: then the back buffer is used. */
    GLuint fbo, colour_rb, depth_rb;
    int fbo_w, fbo_h;
    int fbo_failed;
    int drawn_w, drawn_h;     /* size of the last frame drawn */
    int presented;            /* direct rendering only: the last frame has been swapped */
    char profile[32];
};

static void set_err(char *err, size_t err_size, const char *fmt, ...)
{
    if (!err || err_size == 0)
        return;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err, err_size, fmt, ap);
    va_end(ap);
}

static void free_fbo(lava_video *v);

static void sdl_close(lava_video *v)
{
    if (!v)
        return;
    if (v->gl) {
        SDL_GL_MakeCurrent(v->window, v->gl);
        if (v->render)
            lava_render_destroy(v->render);
        free_fbo(v);
        SDL_GL_DeleteContext(v->gl);
    }
    if (v->window)
        SDL_DestroyWindow(v->window);
    free(v);
    SDL_QuitSubSystem(SDL_INIT_VIDEO);
}

static SDL_Window *make_window(const lava_video_config *c)
{
    Uint32 flags = SDL_WINDOW_OPENGL | SDL_WINDOW_ALLOW_HIGHDPI;
    if (c->resizable)
        flags |= SDL_WINDOW_RESIZABLE;
    if (c->fullscreen)
        flags |= SDL_WINDOW_FULLSCREEN_DESKTOP;
    int x = c->has_position ? c->x : (int)SDL_WINDOWPOS_UNDEFINED;
    int y = c->has_position ? c->y : (int)SDL_WINDOWPOS_UNDEFINED;
    return SDL_CreateWindow(c->title ? c->title : "lavalamp", x, y, c->width, c->height, flags);
}

static void base_attributes(void)
{
    SDL_GL_SetAttribute(SDL_GL_DOUBLEBUFFER, 1);
    SDL_GL_SetAttribute(SDL_GL_DEPTH_SIZE, 24);
    SDL_GL_SetAttribute(SDL_GL_RED_SIZE, 8);
    SDL_GL_SetAttribute(SDL_GL_GREEN_SIZE, 8);
    SDL_GL_SetAttribute(SDL_GL_BLUE_SIZE, 8);
}

static lava_video *sdl_open(const lava_video_config *config, char *err, size_t err_size)
{
    if (!config || config->width <= 0 || config->height <= 0) {
        set_err(err, err_size, "window size %dx%d is not usable",
                config ? config->width : 0, config ? config->height : 0);
        return NULL;
    }
    if (SDL_InitSubSystem(SDL_INIT_VIDEO) != 0) {
        set_err(err, err_size, "cannot open a window: %s", SDL_GetError());
        return NULL;
    }
    /* Without a display SDL falls back to drivers that draw nowhere; a window nobody sees
       is an error unless someone chose that driver on purpose. */
    const char *driver = SDL_GetCurrentVideoDriver();
    if (driver && (!strcmp(driver, "offscreen") || !strcmp(driver, "dummy")) &&
        !getenv("SDL_VIDEODRIVER")) {
        set_err(err, err_size, "cannot open a window: no display found (SDL fell back to its "
                "'%s' video driver; is DISPLAY set?)", driver);
        SDL_QuitSubSystem(SDL_INIT_VIDEO);
        return NULL;
    }
    lava_video *v = calloc(1, sizeof *v);
    if (!v) {
        set_err(err, err_size, "out of memory");
        SDL_QuitSubSystem(SDL_INIT_VIDEO);
        return NULL;
    }
    /* 3.3 core first. If the driver refuses, a default request (legacy profile) gives a
       compatibility context, 4.x on Mesa and NVIDIA, which runs the same shaders. */
    base_attributes();
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 3);
    SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_CORE);
    v->window = make_window(config);
    if (v->window)
        v->gl = SDL_GL_CreateContext(v->window);
    snprintf(v->profile, sizeof v->profile, "core");
    if (!v->gl) {
        char first[256];
        snprintf(first, sizeof first, "%s", SDL_GetError());
        if (v->window)
            SDL_DestroyWindow(v->window);
        SDL_GL_ResetAttributes();
        base_attributes();
        v->window = make_window(config);
        if (!v->window) {
            set_err(err, err_size, "cannot create a window: %s", SDL_GetError());
            sdl_close(v);
            return NULL;
        }
        v->gl = SDL_GL_CreateContext(v->window);
        if (!v->gl) {
            set_err(err, err_size, "cannot create a GL context (3.3 core: %s; default: %s)",
                    first, SDL_GetError());
            sdl_close(v);
            return NULL;
        }
        snprintf(v->profile, sizeof v->profile, "compatibility");
    }
    SDL_GL_MakeCurrent(v->window, v->gl);

    /* Core contexts need glewExperimental; EGL-backed ones report NO_GLX_DISPLAY yet load
       every pointer, so that code is tolerated. */
    glewExperimental = GL_TRUE;
    GLenum ge = glewInit();
    if (ge != GLEW_OK && ge != GLEW_ERROR_NO_GLX_DISPLAY) {
        set_err(err, err_size, "GLEW could not load GL: %s", glewGetErrorString(ge));
        sdl_close(v);
        return NULL;
    }
    if (!glGenVertexArrays || !glCreateShader) {
        set_err(err, err_size, "GL 3.3 entry points are missing (context: %s)",
                (const char *)glGetString(GL_VERSION));
        sdl_close(v);
        return NULL;
    }
    SDL_GL_SetSwapInterval(config->vsync ? 1 : 0); /* best effort: some drivers refuse */

    char why[1024];
    v->render = lava_render_create(why, sizeof why);
    if (!v->render) {
        set_err(err, err_size, "window GL (%s profile): %s", v->profile, why);
        sdl_close(v);
        return NULL;
    }
    return v;
}

static int translate_key(SDL_Keycode sym)
{
    switch (sym) {
    case SDLK_ESCAPE: return LAVA_KEY_ESCAPE;
    case SDLK_LEFT: return LAVA_KEY_LEFT;
    case SDLK_RIGHT: return LAVA_KEY_RIGHT;
    case SDLK_UP: return LAVA_KEY_UP;
    case SDLK_DOWN: return LAVA_KEY_DOWN;
    default: break;
    }
    /* SDL keycodes of printable keys are their unshifted ASCII codes. */
    if (sym >= 32 && sym < 127) {
        if (sym >= 'A' && sym <= 'Z')
            sym += 'a' - 'A';
        return (int)sym;
    }
    if (sym == SDLK_RETURN || sym == SDLK_TAB || sym == SDLK_BACKSPACE)
        return (int)sym;
    return -1;
}

static int sdl_poll_event(lava_video *v, lava_event *e)
{
    SDL_Event ev;
    while (SDL_PollEvent(&ev)) {
        memset(e, 0, sizeof *e);
        switch (ev.type) {
        case SDL_QUIT:
            e->type = LAVA_EVENT_QUIT;
            return 1;
        case SDL_KEYDOWN:
        case SDL_KEYUP: {
            /* Auto-repeat is dropped: a held key is KEY, then KEY_UP when released. */
            if (ev.type == SDL_KEYDOWN && ev.key.repeat)
                break;
            int key = translate_key(ev.key.keysym.sym);
            if (key < 0)
                break;
            e->type = ev.type == SDL_KEYDOWN ? LAVA_EVENT_KEY : LAVA_EVENT_KEY_UP;
            e->key = key;
            return 1;
        }
        case SDL_MOUSEMOTION:
            if (ev.motion.state & SDL_BUTTON_LMASK)
                e->button = 1;
            else if (ev.motion.state & SDL_BUTTON_RMASK)
                e->button = 3;
            else
                break;
            e->type = LAVA_EVENT_DRAG;
            e->dx = (float)ev.motion.xrel;
            e->dy = (float)ev.motion.yrel;
            return 1;
        case SDL_MOUSEWHEEL: {
            float dy = ev.wheel.preciseY;
            if (ev.wheel.direction == SDL_MOUSEWHEEL_FLIPPED)
                dy = -dy;
            if (dy == 0.0f)
                break;
            e->type = LAVA_EVENT_WHEEL;
            e->dy = dy;
            return 1;
        }
        case SDL_WINDOWEVENT:
            switch (ev.window.event) {
            case SDL_WINDOWEVENT_SIZE_CHANGED:
                e->type = LAVA_EVENT_RESIZE;
                SDL_GL_GetDrawableSize(v->window, &e->width, &e->height);
                return 1;
            case SDL_WINDOWEVENT_HIDDEN:
            case SDL_WINDOWEVENT_MINIMIZED:
                e->type = LAVA_EVENT_VISIBILITY;
                e->visible = 0;
                return 1;
            case SDL_WINDOWEVENT_SHOWN:
            case SDL_WINDOWEVENT_RESTORED:
            case SDL_WINDOWEVENT_MAXIMIZED:
                e->type = LAVA_EVENT_VISIBILITY;
                e->visible = 1;
                return 1;
            default:
                break;
            }
            break;
        default:
            break;
        }
    }
    return 0;
}

static void sdl_get_size(lava_video *v, int *w, int *h)
{
    int dw = 0, dh = 0;
    SDL_GL_GetDrawableSize(v->window, &dw, &dh);
    if (w)
        *w = dw;
    if (h)
        *h = dh;
}

static void free_fbo(lava_video *v)
{
    if (v->fbo)
        glDeleteFramebuffers(1, &v->fbo);
    if (v->colour_rb)
        glDeleteRenderbuffers(1, &v->colour_rb);
    if (v->depth_rb)
        glDeleteRenderbuffers(1, &v->depth_rb);
    v->fbo = v->colour_rb = v->depth_rb = 0;
    v->fbo_w = v->fbo_h = 0;
}

/* (Re)allocates the offscreen framebuffer at the drawable's size; 0 when it is usable. */
static int ensure_fbo(lava_video *v, int w, int h)
{
    if (v->fbo_failed)
        return -1;
    if (v->fbo && v->fbo_w == w && v->fbo_h == h)
        return 0;
    if (!v->fbo) {
        glGenFramebuffers(1, &v->fbo);
        glGenRenderbuffers(1, &v->colour_rb);
        glGenRenderbuffers(1, &v->depth_rb);
    }
    glBindRenderbuffer(GL_RENDERBUFFER, v->colour_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
    glBindRenderbuffer(GL_RENDERBUFFER, v->depth_rb);
    glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, w, h);
    glBindRenderbuffer(GL_RENDERBUFFER, 0);
    glBindFramebuffer(GL_FRAMEBUFFER, v->fbo);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER,
                              v->colour_rb);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER,
                              v->depth_rb);
    GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
        /* Draw straight into the window from now on. */
        free_fbo(v);
        v->fbo_failed = 1;
        while (glGetError() != GL_NO_ERROR)
            ;
        return -1;
    }
    v->fbo_w = w;
    v->fbo_h = h;
    return 0;
}

static int sdl_draw(lava_video *v, const lava_scene *scene, char *err, size_t err_size)
{
    int w, h;
    sdl_get_size(v, &w, &h);
    if (w <= 0 || h <= 0)
        return 0;
    glBindFramebuffer(GL_FRAMEBUFFER, ensure_fbo(v, w, h) == 0 ? v->fbo : 0);
    int rc = lava_render_draw(v->render, scene, w, h, err, err_size);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    v->drawn_w = w;
    v->drawn_h = h;
    v->presented = 0;
    return rc;
}

static void sdl_present(lava_video *v)
{
    if (v->fbo && v->drawn_w == v->fbo_w && v->drawn_h == v->fbo_h) {
        glBindFramebuffer(GL_READ_FRAMEBUFFER, v->fbo);
        glBindFramebuffer(GL_DRAW_FRAMEBUFFER, 0);
        glDrawBuffer(GL_BACK);
        glBlitFramebuffer(0, 0, v->fbo_w, v->fbo_h, 0, 0, v->fbo_w, v->fbo_h,
                          GL_COLOR_BUFFER_BIT, GL_NEAREST);
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
    }
    SDL_GL_SwapWindow(v->window);
    v->presented = 1;
}

static int sdl_read_rgb(lava_video *v, unsigned char *rgb, int w, int h)
{
    if (!rgb || w != v->drawn_w || h != v->drawn_h || w <= 0 || h <= 0)
        return -1;
    while (glGetError() != GL_NO_ERROR)
        ;
    if (v->fbo && v->fbo_w == w && v->fbo_h == h) {
        glBindFramebuffer(GL_READ_FRAMEBUFFER, v->fbo);
        glReadBuffer(GL_COLOR_ATTACHMENT0);
    } else {
        /* Drawn straight into the window: the frame is in the back buffer until the swap,
           then in the front buffer (which some systems cannot read back). */
        glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
        glReadBuffer(v->presented ? GL_FRONT : GL_BACK);
    }
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, w, h, GL_RGB, GL_UNSIGNED_BYTE, rgb);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, 0);
    glReadBuffer(GL_BACK);
    if (glGetError() != GL_NO_ERROR)
        return -1;
    /* GL rows start at the bottom; hand out the top row first. */
    size_t stride = (size_t)w * 3;
    for (int y = 0; y < h / 2; y++) {
        unsigned char *a = rgb + (size_t)y * stride, *b = rgb + (size_t)(h - 1 - y) * stride;
        for (size_t i = 0; i < stride; i++) {
            unsigned char t = a[i];
            a[i] = b[i];
            b[i] = t;
        }
    }
    return 0;
}

static void sdl_set_fullscreen(lava_video *v, int on)
{
    SDL_SetWindowFullscreen(v->window, on ? SDL_WINDOW_FULLSCREEN_DESKTOP : 0);
}

static const char *sdl_gl_info(lava_video *v)
{
    return lava_render_gl_info(v->render);
}

/* LAVA_EXPORT (from lavalamp/backend.h): the module is built with -fvisibility=hidden. */
LAVA_EXPORT const lava_video_module lava_video_module_entry = {
    .abi = LAVA_VIDEO_ABI,
    .name = "sdl",
    .open = sdl_open,
    .poll_event = sdl_poll_event,
    .get_size = sdl_get_size,
    .draw = sdl_draw,
    .present = sdl_present,
    .read_rgb = sdl_read_rgb,
    .set_fullscreen = sdl_set_fullscreen,
    .gl_info = sdl_gl_info,
    .close = sdl_close,
};
