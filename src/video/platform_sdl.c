/* The windowed video module: an SDL2 window (own, borderless widget, or someone else's X
   window for xscreensaver) with a GL context, GLEW for the entry points, SDL events turned
   into lava_events, and the widget's see-through background (ARGB visual or XShape).
   This file: opening and closing, drawing and presenting, window management; X11 in
   platform_sdl_x11.c, events in platform_sdl_events.c. */
#include "platform_sdl_internal.h"
#include "lavalamp/error.h"

/* ---- Opening ------------------------------------------------------------------------------- */

static void free_fbo(lava_video *v);
static int sdl_screen_scale(lava_video *v);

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
    lava_sdl_copy_end(v);
    if (v->window)
        SDL_DestroyWindow(v->window);   /* a foreign window is left to its owner */
    if (v->xdpy)
        XCloseDisplay(v->xdpy);
    free(v->shape_pixels);
    free(v->rects);
    free(v);
    SDL_QuitSubSystem(SDL_INIT_VIDEO);
}

/* The default 600x900 is taller than a 1366x768 laptop screen: there the title bar would be
   off the top. A window asked for without a size takes at most 90% of the first display's
   usable height (panels left out) and width, keeping its shape. */
static void fit_screen(int *w, int *h)
{
    SDL_Rect b;
    if (SDL_GetNumVideoDisplays() < 1 || SDL_GetDisplayUsableBounds(0, &b) != 0)
        return;
    double scale = SDL_min(0.9 * b.h / *h, 0.9 * b.w / *w);
    if (scale < 1.0) {
        *w = SDL_max(16, (int)(*w * scale));
        *h = SDL_max(16, (int)(*h * scale));
    }
}

/* A kept position may name a monitor that is gone (or one past X's 16-bit coordinates):
   unless a good part of the window is on some display, it goes onto the first one. */
static void keep_on_screen(int *x, int *y, int w, int h)
{
    const int enough = 32;
    int displays = SDL_GetNumVideoDisplays();
    for (int i = 0; i < displays; i++) {
        SDL_Rect b;
        if (SDL_GetDisplayBounds(i, &b) != 0)
            continue;
        int across = SDL_min(*x + w, b.x + b.w) - SDL_max(*x, b.x);
        int down = SDL_min(*y + h, b.y + b.h) - SDL_max(*y, b.y);
        if (across >= SDL_min(enough, w) && down >= SDL_min(enough, h))
            return;
    }
    SDL_Rect b;
    if (displays < 1 || SDL_GetDisplayBounds(0, &b) != 0)
        return;
    *x = SDL_max(b.x, SDL_min(*x, b.x + b.w - w));
    *y = SDL_max(b.y, SDL_min(*y, b.y + b.h - h));
}

/* cover: the monitor a fullscreen window covers (NULL: none); wm_fullscreen: the window
   manager, not SDL, is asked to make it fullscreen, once it is mapped. */
static SDL_Window *make_window(const lava_video_config *c, const SDL_Rect *cover,
                               int wm_fullscreen)
{
    Uint32 flags = SDL_WINDOW_OPENGL | SDL_WINDOW_ALLOW_HIGHDPI;
    if (c->resizable && !c->borderless)
        flags |= SDL_WINDOW_RESIZABLE;
    if (c->fullscreen && !wm_fullscreen)
        flags |= SDL_WINDOW_FULLSCREEN_DESKTOP;
    if (c->borderless)
        flags |= SDL_WINDOW_BORDERLESS;
    if (c->on_top)
        flags |= SDL_WINDOW_ALWAYS_ON_TOP;
    /* Mapped once its hints are set (open_own), so the window manager sees them at once. */
    if (c->desk_widget)
        flags |= SDL_WINDOW_SKIP_TASKBAR | SDL_WINDOW_HIDDEN;
    int x = c->has_position ? c->x : (int)SDL_WINDOWPOS_UNDEFINED;
    int y = c->has_position ? c->y : (int)SDL_WINDOWPOS_UNDEFINED;
    int w = c->width, h = c->height;
    if (c->fit_screen)
        fit_screen(&w, &h);
    if (c->has_position)
        keep_on_screen(&x, &y, w, h);
    if (cover) {
        flags |= SDL_WINDOW_BORDERLESS;
        x = cover->x;
        y = cover->y;
        w = cover->w;
        h = cover->h;
    }
    return SDL_CreateWindow(c->title ? c->title : "lavalamp", x, y, w, h, flags);
}

void lava_sdl_base_attributes(int alpha)
{
    SDL_GL_SetAttribute(SDL_GL_DOUBLEBUFFER, 1);
    SDL_GL_SetAttribute(SDL_GL_DEPTH_SIZE, 24);
    SDL_GL_SetAttribute(SDL_GL_RED_SIZE, 8);
    SDL_GL_SetAttribute(SDL_GL_GREEN_SIZE, 8);
    SDL_GL_SetAttribute(SDL_GL_BLUE_SIZE, 8);
    SDL_GL_SetAttribute(SDL_GL_ALPHA_SIZE, alpha ? 8 : 0);
}

/* Own window: 3.3 core first. If the driver refuses, a default request (legacy profile)
   gives a compatibility context, 4.x on Mesa and NVIDIA, which runs the same shaders. With
   an ARGB visual forced, only the legacy request uses the window's visual, so it goes
   first. Returns 0, or -1 with a reason. */
static int create_own(lava_video *v, const lava_video_config *config, int legacy_only,
                      char *err, size_t err_size)
{
    char first[256] = "not tried";
    if (!legacy_only) {
        lava_sdl_base_attributes(v->argb);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 3);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_CORE);
        v->window = make_window(config, v->covers_screen ? &v->cover : NULL, v->wm_fullscreen);
        if (v->window)
            v->gl = SDL_GL_CreateContext(v->window);
        snprintf(v->profile, sizeof v->profile, "core");
        if (v->gl)
            return 0;
        snprintf(first, sizeof first, "%s", SDL_GetError());
        if (v->window)
            SDL_DestroyWindow(v->window);
        v->window = NULL;
    }
    SDL_GL_ResetAttributes();
    lava_sdl_base_attributes(v->argb);
    v->window = make_window(config, v->covers_screen ? &v->cover : NULL, v->wm_fullscreen);
    if (!v->window) {
        lava_fail(err, err_size, "cannot create a window: %s", SDL_GetError());
        return -1;
    }
    v->gl = SDL_GL_CreateContext(v->window);
    if (!v->gl) {
        lava_fail(err, err_size, "cannot create a GL context (3.3 core: %s; default: %s)",
                  first, SDL_GetError());
        SDL_DestroyWindow(v->window);
        v->window = NULL;
        return -1;
    }
    snprintf(v->profile, sizeof v->profile, "compatibility");
    return 0;
}

/* Mesa's software rasterizer (llvmpipe) hands each frame's pixels to a thread per core. For
   a small window the hand-over costs more than it saves: the box2d backend in a 320x480
   window at 30 fps used 5.2% of a core with them and 3.7% without (docs/ARCHITECTURE.md,
   "Drawing a frame"); at 600x900 the two cost the same. Mesa reads LP_NUM_THREADS when the
   display's GL screen opens, so this runs before any GL call; the user's own setting wins,
   and other drivers ignore it. The choice stays if the window grows later. */
void lava_sdl_fit_software_rasterizer(int width, int height)
{
    if (width > 0 && height > 0 && (long)width * height <= SMALL_WINDOW_PIXELS)
        setenv("LP_NUM_THREADS", "0", 0);
}

/* Starts SDL's video; its driver's name in *driver_out (NULL when it has none), or -1 with
   a reason, also when SDL fell back to a driver that draws nowhere. */
static int sdl_start_video(const lava_video_config *config, const char **driver_out, char *err,
                           size_t err_size)
{
    /* SDL keeps the system screensaver off while a window is open; a saver, a hack or a
       widget must not. */
    if (config->allow_screensaver || config->foreign_window || config->foreign_root)
        SDL_SetHint(SDL_HINT_VIDEO_ALLOW_SCREENSAVER, "1");
    if (SDL_InitSubSystem(SDL_INIT_VIDEO) != 0) {
        lava_fail(err, err_size, "SDL's video would not start: %s", SDL_GetError());
        return -1;
    }
    /* Without a display SDL falls back to drivers that draw nowhere; a window nobody sees
       is an error unless someone chose that driver on purpose. */
    const char *driver = SDL_GetCurrentVideoDriver();
    if (driver && (!strcmp(driver, "offscreen") || !strcmp(driver, "dummy")) &&
        !getenv("SDL_VIDEODRIVER")) {
        char fallback[32];
        snprintf(fallback, sizeof fallback, "%s", driver);
        SDL_QuitSubSystem(SDL_INIT_VIDEO);
        /* With DISPLAY set, X11 itself failed: ask it again, for its reason. */
        char why[256] = "is DISPLAY set?";
        if (getenv("DISPLAY") && SDL_VideoInit("x11") != 0)
            snprintf(why, sizeof why, "X11 on DISPLAY=%s: %s", getenv("DISPLAY"),
                     SDL_GetError());
        else if (getenv("DISPLAY"))
            SDL_VideoQuit();
        lava_fail(err, err_size, "no display found (SDL fell back to its '%s' video driver; "
                  "%s)", fallback, why);
        return -1;
    }
    *driver_out = driver;
    return 0;
}

/* The monitor a fullscreen window covers, into v->cover; -1 with a reason when the screen
   has no such monitor. SDL makes a window fullscreen on one of its displays, which are the
   screen's outputs: a monitor that is not one of them (two made of one wide output, as
   xrandr --setmonitor does) is covered by the window's own size and the window manager's
   fullscreen state instead. */
static int choose_cover(lava_video *v, int monitor, char *err, size_t err_size)
{
    SDL_Rect monitors[LAVA_SDL_MAX_MONITORS];
    int n = lava_sdl_monitors(v->xdpy, monitors, LAVA_SDL_MAX_MONITORS);
    if (monitor < 0)
        monitor = 0;
    if (n == 0) {
        lava_fail(err, err_size, "no monitor found to cover");
        return -1;
    }
    if (monitor >= n) {
        lava_fail(err, err_size, "--monitor %d: this screen has %d monitor%s (0..%d)", monitor,
                  n, n == 1 ? "" : "s", n - 1);
        return -1;
    }
    v->cover = monitors[monitor];
    v->covers_screen = 1;
    v->wm_fullscreen = 1;
    for (int i = 0; i < SDL_GetNumVideoDisplays(); i++) {
        SDL_Rect b;
        if (SDL_GetDisplayBounds(i, &b) == 0 && SDL_RectEquals(&b, &v->cover))
            v->wm_fullscreen = 0;
    }
    return 0;
}

/* Our own window (plain, fullscreen, widget) with its context; -1 with a reason. */
static int open_own(lava_video *v, const lava_video_config *config, int x11, char *err,
                    size_t err_size)
{
    if (!config->fullscreen && !config->cover_screen)
        lava_sdl_fit_software_rasterizer(config->width, config->height);
    if (x11)
        v->xdpy = XOpenDisplay(NULL);
    lava_video_config sized;
    if (config->scale_to_screen) {
        int k = sdl_screen_scale(v);
        sized = *config;
        sized.width = SDL_min(16384, config->width * k);
        sized.height = SDL_min(16384, config->height * k);
        config = &sized;
    }
    if (config->cover_screen && choose_cover(v, config->monitor, err, err_size) != 0)
        return -1;
    if ((config->borderless || config->cover_screen) && v->xdpy)
        lava_sdl_motif_hints_atom(v->xdpy);
    if (config->see_through)
        lava_sdl_choose_see_through(v);
    int rc = create_own(v, config, v->argb, err, err_size);
    if (rc != 0 && v->argb) {
        /* The ARGB visual would not do: an opaque window, cut to shape. */
        SDL_SetHint(SDL_HINT_VIDEO_X11_WINDOW_VISUALID, "");
        v->argb = 0;
        int event_base, error_base;
        v->shaped = v->xdpy && XShapeQueryExtension(v->xdpy, &event_base, &error_base);
        rc = create_own(v, config, 0, err, err_size);
    }
    if (rc != 0)
        return -1;
    if (v->xdpy)
        v->xwin = lava_sdl_x11_window_of(v->window);
    if (v->argb && v->xdpy) {
        int event_base, error_base;
        v->input_shaped = XShapeQueryExtension(v->xdpy, &event_base, &error_base);
    }
    if (!v->xwin)
        v->shaped = v->input_shaped = 0;
    v->desk_widget = config->desk_widget;
    if (v->wm_fullscreen)
        lava_sdl_ask_fullscreen(v, 1);
    v->windowed_w = config->width;
    v->windowed_h = config->height;
    fit_screen(&v->windowed_w, &v->windowed_h);
    if (config->desk_widget) {
        lava_sdl_desk_widget_hints(v, config->on_top);
        SDL_ShowWindow(v->window);
    }
    if (config->hide_pointer)
        SDL_ShowCursor(SDL_DISABLE);
    v->shown = 1;
    return 0;
}

/* The window's context made current and loaded (GLEW), the renderer created in it, and
   frames shown by copying where that pays; -1 with a reason. */
static int start_gl(lava_video *v, const lava_video_config *config, char *err, size_t err_size)
{
    SDL_GL_MakeCurrent(v->window, v->gl);

    /* Core contexts need glewExperimental; EGL-backed ones report NO_GLX_DISPLAY yet load
       every pointer, so that code is tolerated. */
    glewExperimental = GL_TRUE;
    GLenum ge = glewInit();
    if (ge != GLEW_OK && ge != GLEW_ERROR_NO_GLX_DISPLAY) {
        lava_fail(err, err_size, "GLEW could not load GL: %s", glewGetErrorString(ge));
        return -1;
    }
    if (!glGenVertexArrays || !glCreateShader) {
        lava_fail(err, err_size, "GL 3.3 entry points are missing (context: %s)",
                  (const char *)glGetString(GL_VERSION));
        return -1;
    }
    GLint double_buffer = 1;
    glGetIntegerv(GL_DOUBLEBUFFER, &double_buffer);
    while (glGetError() != GL_NO_ERROR)
        ;
    v->single_buffer = !double_buffer;
    SDL_GL_SetSwapInterval(config->vsync ? 1 : 0); /* best effort: some drivers refuse */

    char why[1024];
    v->render = lava_render_create(why, sizeof why);
    if (!v->render) {
        lava_fail(err, err_size, "window GL (%s profile): %s", v->profile, why);
        return -1;
    }
    lava_sdl_region_start(v);
    lava_sdl_present_by_copy(v);
    return 0;
}

static lava_video *sdl_open(const lava_video_config *config, char *err, size_t err_size)
{
    if (!config || config->width <= 0 || config->height <= 0) {
        lava_fail(err, err_size, "window size %dx%d is not usable",
                  config ? config->width : 0, config ? config->height : 0);
        return NULL;
    }
    const char *driver;
    if (sdl_start_video(config, &driver, err, err_size) != 0)
        return NULL;
    int x11 = driver && strcmp(driver, "x11") == 0;
    int foreign = config->foreign_window || config->foreign_root;
    /* Xlib's handlers are the process's, so this one covers SDL's own connection too. */
    lava_sdl_x11_on_lost(config->display_lost_status, x11);
    if (foreign && !x11) {
        lava_fail(err, err_size, "drawing into another window needs X11 (SDL's video driver "
                  "is '%s')", driver ? driver : "none");
        SDL_QuitSubSystem(SDL_INIT_VIDEO);
        return NULL;
    }
    lava_video *v = calloc(1, sizeof *v);
    if (!v) {
        lava_fail(err, err_size, "out of memory");
        SDL_QuitSubSystem(SDL_INIT_VIDEO);
        return NULL;
    }
    v->drag_moves = config->drag_moves;
    int rc = foreign ? lava_sdl_create_foreign(v, config, err, err_size)
                     : open_own(v, config, x11, err, err_size);
    if (rc != 0) {
        sdl_close(v);
        return NULL;
    }
    v->told_visible = 1;   /* the core starts out assuming the window is seen */
    if (v->xdpy && v->xwin) {
        /* Added to what this connection already asks of a foreign window (nothing) or of
           ours (nothing: SDL asks on its own connection). */
        XSelectInput(v->xdpy, v->xwin, VisibilityChangeMask | ExposureMask);
        XFlush(v->xdpy);
    }
    if (start_gl(v, config, err, err_size) != 0) {
        sdl_close(v);
        return NULL;
    }
    return v;
}

/* ---- Drawing ------------------------------------------------------------------------------- */

static void sdl_get_size(lava_video *v, int *w, int *h)
{
    int dw = 0, dh = 0;
    if (v->foreign) {
        dw = v->fw;
        dh = v->fh;
    } else {
        SDL_GL_GetDrawableSize(v->window, &dw, &dh);
    }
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
    if (w <= 0 || h <= 0 || v->gone)
        return 0;
    lava_sdl_copy_check(v, w, h);
    lava_sdl_follow_compositor(v);
    /* Only the widget's outline pass needs a framebuffer of ours. */
    if ((v->shaped || v->input_shaped) && ensure_fbo(v, w, h) == 0)
        lava_sdl_update_shape(v, scene, w, h);
    /* The renderer composes the frame in its own framebuffer and ends with one copy into
       the window's buffer, so even a single-buffered window never shows a frame half drawn
       (and no second full-window copy is needed here). */
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glDrawBuffer(v->single_buffer ? GL_FRONT : GL_BACK);
    int rc;
    if (v->argb && !v->compositor_gone) {
        lava_scene clear = *scene;
        clear.transparent = 1;
        rc = lava_render_draw(v->render, &clear, w, h, err, err_size);
    } else {
        rc = lava_render_draw(v->render, scene, w, h, err, err_size);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    v->drawn_w = w;
    v->drawn_h = h;
    return rc;
}

static void sdl_present(lava_video *v)
{
    if (v->gone)
        return;
    if (v->copy_sub && v->swaps_left > 0) {
        /* A change of size: swapped, so that GLX reads the window's size again; the swap
           leaves the back buffer undefined, so the renderer and the next copy redo it all.
           Twice: a resize that came while a frame was drawn is seen by the next one. */
        SDL_GL_SwapWindow(v->window);
        v->swaps_left--;
        v->exposed = 1;
        lava_render_keep_target(v->render, 0);
        lava_render_keep_target(v->render, 1);
    } else if (v->copy_sub) {
        int rects[LAVA_RENDER_RECTS][4];
        int n = lava_render_changed(v->render, rects);
        if (v->exposed) {
            const int all[4] = { v->has_region ? v->region.x : 0,
                                 v->has_region ? v->root_h - v->region.y - v->region.h : 0,
                                 v->drawn_w, v->drawn_h };
            memcpy(rects[0], all, sizeof all);
            n = 1;
            v->exposed = 0;
        }
        for (int i = 0; i < n; i++)
            v->copy_sub(glXGetCurrentDisplay(), v->xwin, rects[i][0], rects[i][1], rects[i][2],
                        rects[i][3]);
        if (n == 0)
            glFlush();
    } else if (v->single_buffer) {
        glFlush();
    } else {
        SDL_GL_SwapWindow(v->window);
    }
}

/* The renderer keeps the last frame in its own framebuffer: readable after the swap too. */
static int sdl_read_rgb(lava_video *v, unsigned char *rgb, int w, int h)
{
    if (!rgb || w != v->drawn_w || h != v->drawn_h || w <= 0 || h <= 0)
        return -1;
    return lava_render_read_rgb(v->render, rgb, w, h);
}

/* ---- Window management --------------------------------------------------------------------- */

static void sdl_set_fullscreen(lava_video *v, int on)
{
    if (v->foreign)
        return;
    if (v->wm_fullscreen)
        lava_sdl_ask_fullscreen(v, on);
    else
        SDL_SetWindowFullscreen(v->window, on ? SDL_WINDOW_FULLSCREEN_DESKTOP : 0);
    if (!on && v->covers_screen) {
        /* Started fullscreen, the window itself was made borderless at the screen's size
           (make_window): leaving fullscreen gives it its frame and the first window's size
           back, not a screen-sized borderless window. */
        v->covers_screen = 0;
        SDL_SetWindowBordered(v->window, SDL_TRUE);
        SDL_SetWindowSize(v->window, v->windowed_w, v->windowed_h);
        SDL_SetWindowPosition(v->window, SDL_WINDOWPOS_CENTERED, SDL_WINDOWPOS_CENTERED);
    }
}

static const char *sdl_gl_info(lava_video *v)
{
    return lava_render_gl_info(v->render);
}

static void sdl_get_position(lava_video *v, int *x, int *y)
{
    int wx = 0, wy = 0;
    if (!v->foreign)
        SDL_GetWindowPosition(v->window, &wx, &wy);
    if (x)
        *x = wx;
    if (y)
        *y = wy;
}

static void sdl_set_on_top(lava_video *v, int on)
{
    if (v->foreign)
        return;
    if (v->desk_widget && v->xdpy && v->xwin) {
        /* Its window type changes with it (desktop or dock), which a window manager reads
           when the window is mapped: shown again, where it was. */
        int x, y;
        SDL_GetWindowPosition(v->window, &x, &y);
        SDL_HideWindow(v->window);
        lava_sdl_desk_widget_hints(v, on);
        SDL_ShowWindow(v->window);
        SDL_SetWindowPosition(v->window, x, y);
        return;
    }
    SDL_SetWindowAlwaysOnTop(v->window, on ? SDL_TRUE : SDL_FALSE);
}

/* The line of overlay text under a point of the window, laid out as the renderer lays it
   out for the window's size now. */
static int sdl_text_line_at(lava_video *v, const char *text, int panel, int scale, int x,
                            int y)
{
    int w, h;
    sdl_get_size(v, &w, &h);
    lava_text_layout t;
    lava_render_text_layout(text, panel, scale, w, h, &t);
    return lava_render_text_line_at(&t, x, y);
}

/* The desktop's own word first ($GDK_SCALE, as GTK and Qt's desktops set it), else the
   X resource Xft.dpi (192 on a 2x screen) over 96; 1 when neither says. */
static int sdl_screen_scale(lava_video *v)
{
    const char *gdk = getenv("GDK_SCALE");
    if (gdk && gdk[0] >= '1' && gdk[0] <= '9' && !gdk[1])
        return gdk[0] - '0';
    const char *resources = v->xdpy ? XResourceManagerString(v->xdpy) : NULL;
    const char *dpi = resources ? strstr(resources, "Xft.dpi:") : NULL;
    if (dpi) {
        double d = strtod(dpi + 8, NULL);
        if (d >= 96.0 * 1.5 && d < 96.0 * 10)
            return (int)(d / 96.0 + 0.5);
    }
    return 1;
}

static void sdl_set_size(lava_video *v, int width, int height)
{
    if (!v->foreign)
        SDL_SetWindowSize(v->window, width, height);
}

static int sdl_monitor_count(lava_video *v)
{
    if (v->foreign)
        return v->has_region ? v->monitors : 1;   /* else one lamp over the whole root */
    SDL_Rect monitors[LAVA_SDL_MAX_MONITORS];
    int n = lava_sdl_monitors(v->xdpy, monitors, LAVA_SDL_MAX_MONITORS);
    return n > 0 ? n : 1;
}

static void sdl_time_next_frame(lava_video *v)
{
    lava_render_time_next_frame(v->render);
}

static int sdl_stage_times(lava_video *v, double sums[LAVA_STAGE_COUNT])
{
    return lava_render_stage_times(v->render, sums);
}

/* LAVA_EXPORT (from lavalamp/backend.h): the module is built with -fvisibility=hidden. */
LAVA_EXPORT const lava_video_module lava_video_module_entry = {
    .abi = LAVA_VIDEO_ABI,
    .name = "sdl",
    .open = sdl_open,
    .poll_event = lava_sdl_poll_event,
    .get_size = sdl_get_size,
    .draw = sdl_draw,
    .present = sdl_present,
    .read_rgb = sdl_read_rgb,
    .set_fullscreen = sdl_set_fullscreen,
    .gl_info = sdl_gl_info,
    .close = sdl_close,
    .get_position = sdl_get_position,
    .set_on_top = sdl_set_on_top,
    .text_line_at = sdl_text_line_at,
    .monitor_count = sdl_monitor_count,
    .screen_scale = sdl_screen_scale,
    .set_size = sdl_set_size,
    .time_next_frame = sdl_time_next_frame,
    .stage_times = sdl_stage_times,
};
