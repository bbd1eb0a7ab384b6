/* The windowed video module: an SDL2 window (own, borderless widget, or someone else's X
   window for xscreensaver) with a GL context, GLEW for the entry points, SDL events turned
   into lava_events, and the widget's see-through background (ARGB visual or XShape). */
#include "video.h"
#include "render.h"
#include "gl.h"
#include "lavalamp/error.h"

#include <SDL.h>
#include <SDL_syswm.h>
#include <GL/glx.h>
#include <X11/Xlib.h>
#include <X11/Xatom.h>
#include <X11/Xproto.h>
#include <X11/Xutil.h>
#include <X11/extensions/shape.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define DRAG_SLOP 3               /* pixels a press may move and still count as a click */
#define SHAPE_ALPHA_MIN 8         /* 0..255: pixels with less coverage are cut out */
/* Windows of at most this many pixels (400x600) are rasterized on the drawing thread alone
   when Mesa draws on the CPU (fit_software_rasterizer). */
#define SMALL_WINDOW_PIXELS (400L * 600L)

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
    int single_buffer;        /* the window's visual has no back buffer (foreign windows) */
    /* Software GL: frames are shown by copying what changed from the back buffer, which is
       then never swapped and keeps the last frame (see present_by_copy). NULL: swapped. */
    void (*copy_sub)(Display *, GLXDrawable, int, int, int, int);
    int exposed;              /* the window lost what it showed: the next present copies all */
    int swaps_left;           /* frames still to swap, not copy, after a change of size */
    char profile[32];

    /* Our own X connection (SDL keeps its own): the foreign window's size and state, the
       widget's shape. NULL when neither is needed. */
    Display *xdpy;
    Window xwin;              /* the X window drawn into */

    /* Visibility: the core hears VISIBILITY when `shown && !obscured` changes. shown follows
       SDL's window events (foreign: the map state); obscured, X's VisibilityNotify, asked for
       on our own connection since SDL turns it into no event: a window fully covered by
       others is as unseen as a minimised one. (Under a compositor windows are never
       obscured: there only hiding and minimising count.) */
    int shown, obscured, told_visible;

    /* Foreign window: its size and state as last read, events still to hand out. */
    int foreign;
    int fw, fh;
    int round_checked;        /* polled once during this round of poll_event calls */
    int pending_resize;
    int gone;                 /* 1: the window went away; 2: and QUIT has been reported */

    /* Widget: dragging the window, see-through background. */
    int drag_moves;
    int dragging, drag_moved, drag_gx, drag_gy, drag_wx, drag_wy;
    int pending_moved;
    int argb;                 /* per-pixel alpha: drawn with a transparent clear */
    int shaped;               /* no compositor: the window is cut to the lamp's outline */
    int shape_w, shape_h;
    unsigned shape_serial;
    float shape_view[16], shape_proj[16];
    int shape_valid, shape_overlay;
    unsigned char *shape_pixels;
    size_t shape_capacity;
    XRectangle *rects;
    size_t rect_capacity;
};

/* ---- X errors ------------------------------------------------------------------------------ */

/* Xlib's default handler exits on any error. Drawing into someone else's window, errors are
   how we learn that it went away (BadWindow, BadDrawable from a swap): count them, and let
   the next XGetWindowAttributes decide. The handler is process-wide, as Xlib's is. */
static volatile int x_errors;

/* present_by_copy's: the handler it replaced, and a copy the X server refused. */
static int (*x_error_before)(Display *, XErrorEvent *);
static int copy_handler_set;
static int shm_opcode = -1;
static volatile int copy_failed;

static int on_x_error(Display *d, XErrorEvent *e)
{
    (void)d;
    (void)e;
    x_errors++;
    return 0;
}

/* The X server itself went away: as quiet as the window vanishing, with the status the core
   asked for. Xlib ends the process if a handler returns, and nothing of the display can be
   used any more, so it ends here. */
static int x_lost_status;
static int on_x_io_error(Display *d)
{
    (void)d;
    _exit(x_lost_status);
}

/* The (virtual) root window: some desktops draw on a window marked __SWM_VROOT. */
static Window virtual_root(Display *d)
{
    Window root = DefaultRootWindow(d), parent, *children = NULL;
    unsigned n = 0;
    Atom vroot = XInternAtom(d, "__SWM_VROOT", False);
    Window found = root;
    if (XQueryTree(d, root, &root, &parent, &children, &n)) {
        for (unsigned i = 0; i < n && found == DefaultRootWindow(d); i++) {
            Atom type;
            int format;
            unsigned long items, after;
            unsigned char *data = NULL;
            if (XGetWindowProperty(d, children[i], vroot, 0, 1, False, XA_WINDOW, &type,
                                   &format, &items, &after, &data) == Success &&
                type == XA_WINDOW && items == 1 && data)
                found = *(Window *)data;
            if (data)
                XFree(data);
        }
        if (children)
            XFree(children);
    }
    return found;
}

/* ---- Opening ------------------------------------------------------------------------------- */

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
    if (v->copy_sub && copy_handler_set) {
        XSetErrorHandler(x_error_before);
        copy_handler_set = 0;
        x_error_before = NULL;
    }
    if (v->window)
        SDL_DestroyWindow(v->window);   /* a foreign window is left to its owner */
    if (v->xdpy)
        XCloseDisplay(v->xdpy);
    free(v->shape_pixels);
    free(v->rects);
    free(v);
    SDL_QuitSubSystem(SDL_INIT_VIDEO);
}

static SDL_Window *make_window(const lava_video_config *c)
{
    Uint32 flags = SDL_WINDOW_OPENGL | SDL_WINDOW_ALLOW_HIGHDPI;
    if (c->resizable && !c->borderless)
        flags |= SDL_WINDOW_RESIZABLE;
    if (c->fullscreen)
        flags |= SDL_WINDOW_FULLSCREEN_DESKTOP;
    if (c->borderless)
        flags |= SDL_WINDOW_BORDERLESS;
    if (c->on_top)
        flags |= SDL_WINDOW_ALWAYS_ON_TOP;
    int x = c->has_position ? c->x : (int)SDL_WINDOWPOS_UNDEFINED;
    int y = c->has_position ? c->y : (int)SDL_WINDOWPOS_UNDEFINED;
    int w = c->width, h = c->height;
    SDL_Rect screen;
    if (c->cover_screen && SDL_GetDisplayBounds(0, &screen) == 0) {
        flags |= SDL_WINDOW_BORDERLESS;
        x = screen.x;
        y = screen.y;
        w = screen.w;
        h = screen.h;
    }
    return SDL_CreateWindow(c->title ? c->title : "lavalamp", x, y, w, h, flags);
}

static void base_attributes(int alpha)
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
        base_attributes(v->argb);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_MAJOR_VERSION, 3);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_MINOR_VERSION, 3);
        SDL_GL_SetAttribute(SDL_GL_CONTEXT_PROFILE_MASK, SDL_GL_CONTEXT_PROFILE_CORE);
        v->window = make_window(config);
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
    base_attributes(v->argb);
    v->window = make_window(config);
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
static void fit_software_rasterizer(int width, int height)
{
    if (width > 0 && height > 0 && (long)width * height <= SMALL_WINDOW_PIXELS)
        setenv("LP_NUM_THREADS", "0", 0);
}

/* Someone else's window. SDL must be told it is a GL window before it wraps it, and the
   context must use the window's own visual: a core request picks an FBConfig that may not
   match it (BadMatch), a legacy one does not (a 4.x compatibility context on Mesa). */
static int create_foreign(lava_video *v, const lava_video_config *config, char *err,
                          size_t err_size)
{
    v->xdpy = XOpenDisplay(NULL);
    if (!v->xdpy) {
        lava_fail(err, err_size, "cannot open the X display '%s'",
                  getenv("DISPLAY") ? getenv("DISPLAY") : "");
        return -1;
    }
    XSetErrorHandler(on_x_error);
    XSetIOErrorHandler(on_x_io_error);
    v->xwin = config->foreign_window ? (Window)config->foreign_window : virtual_root(v->xdpy);
    XWindowAttributes wa;
    if (!XGetWindowAttributes(v->xdpy, v->xwin, &wa)) {
        lava_fail(err, err_size, "there is no X window 0x%lx", (unsigned long)v->xwin);
        return -1;
    }
    v->foreign = 1;
    v->fw = wa.width;
    v->fh = wa.height;
    fit_software_rasterizer(wa.width, wa.height);
    v->shown = wa.map_state == IsViewable;

    SDL_SetHint(SDL_HINT_VIDEO_FOREIGN_WINDOW_OPENGL, "1");
    SDL_GL_ResetAttributes();
    base_attributes(0);
    v->window = SDL_CreateWindowFrom((const void *)(uintptr_t)v->xwin);
    if (!v->window) {
        lava_fail(err, err_size, "cannot use X window 0x%lx: %s", (unsigned long)v->xwin,
                  SDL_GetError());
        return -1;
    }
    /* SDL installs its own X error handler when its video starts; ours must win. */
    XSetErrorHandler(on_x_error);
    v->gl = SDL_GL_CreateContext(v->window);
    if (!v->gl) {
        lava_fail(err, err_size, "cannot create a GL context for X window 0x%lx: %s",
                  (unsigned long)v->xwin, SDL_GetError());
        return -1;
    }
    XSetErrorHandler(on_x_error);
    snprintf(v->profile, sizeof v->profile, "compatibility");
    return 0;
}

/* Is a compositing manager running (so an ARGB window shows the desktop through)? */
static int have_compositor(Display *d)
{
    char name[32];
    snprintf(name, sizeof name, "_NET_WM_CM_S%d", DefaultScreen(d));
    return XGetSelectionOwner(d, XInternAtom(d, name, False)) != None;
}

/* Widget background: an ARGB visual under a compositor (SDL is told to use it), else the
   window is shaped to the lamp once it exists. */
static void choose_see_through(lava_video *v)
{
    if (!v->xdpy)
        return;
    XVisualInfo vi;
    if (have_compositor(v->xdpy) &&
        XMatchVisualInfo(v->xdpy, DefaultScreen(v->xdpy), 32, TrueColor, &vi)) {
        char id[32];
        snprintf(id, sizeof id, "0x%lx", (unsigned long)vi.visualid);
        SDL_SetHint(SDL_HINT_VIDEO_X11_WINDOW_VISUALID, id);
        v->argb = 1;
    } else {
        int event_base, error_base;
        v->shaped = XShapeQueryExtension(v->xdpy, &event_base, &error_base);
    }
}

/* SDL marks a borderless window for the window manager (Motif hints: no decorations) only
   when the hints' atom already exists, as a running manager makes it; otherwise a manager
   started later would decorate it. The atom is made first, so that SDL's hints are on the
   window before it is mapped. */
static void make_motif_hints_atom(Display *d)
{
    XInternAtom(d, "_MOTIF_WM_HINTS", False);
    XSync(d, False);
}

static Window x11_window_of(SDL_Window *w)
{
    SDL_SysWMinfo info;
    SDL_VERSION(&info.version);
    if (SDL_GetWindowWMInfo(w, &info) && info.subsystem == SDL_SYSWM_X11)
        return info.info.x11.window;
    return None;
}

/* On a software rasteriser (Mesa's llvmpipe, softpipe) every pixel a swap shows is copied by
   the CPU, a whole window each frame though only the wax moved. There, when GLX offers
   glXCopySubBufferMESA, a frame is shown by copying only the rectangle the renderer changed
   from the back buffer to the window; the back buffer is never swapped, so it keeps the
   last frame (the extension leaves it as it was) and the renderer too copies only what
   changed into it. Anything that may have cost the window its pixels (Expose, a change of
   visibility) makes the next present copy all. Not for GPUs: a swap is no copy there, and
   this one would not wait for the display's refresh.
   Mesa's software GLX learns the window's size only at a swap, so around a change of size
   frames are swapped (see sdl_present); a copy that still missed the size (a resize in
   flight) fails in the X server (BadValue), and that error is taken here instead of
   ending the program: the next frames are swapped and copy everything. */

static int on_copy_error(Display *d, XErrorEvent *e)
{
    int put = (e->request_code == shm_opcode && e->minor_code == 3 /* X_ShmPutImage */) ||
              e->request_code == X_PutImage;
    if (put && (e->error_code == BadValue || e->error_code == BadMatch)) {
        copy_failed = 1;
        return 0;
    }
    return x_error_before ? x_error_before(d, e) : 0;
}

static void present_by_copy(lava_video *v)
{
    if (v->single_buffer || !v->xdpy || !v->xwin)
        return;
    const char *renderer = (const char *)glGetString(GL_RENDERER);
    if (!renderer || (strncmp(renderer, "llvmpipe", 8) != 0 &&
                      strncmp(renderer, "softpipe", 8) != 0))
        return;
    Display *d = glXGetCurrentDisplay();
    if (!d || !glXGetCurrentContext() || glXGetCurrentDrawable() != v->xwin)
        return;
    const char *ext = glXQueryExtensionsString(d, DefaultScreen(d));
    if (!ext || !strstr(ext, "GLX_MESA_copy_sub_buffer"))
        return;
    void (*f)(void) = glXGetProcAddressARB((const GLubyte *)"glXCopySubBufferMESA");
    if (!f)
        return;
    int event_base, error_base;
    if (!XQueryExtension(d, "MIT-SHM", &shm_opcode, &event_base, &error_base))
        shm_opcode = -1;
    if (!copy_handler_set) {
        /* Whichever handler was there (Xlib's, SDL's, ours for foreign windows) still hears
           every other error. */
        x_error_before = XSetErrorHandler(on_copy_error);
        copy_handler_set = 1;
    }
    /* A function pointer converted back to its own type. */
    v->copy_sub = (void (*)(Display *, GLXDrawable, int, int, int, int))f;
    v->exposed = 1;
    v->swaps_left = 2;
    lava_render_keep_target(v->render, 1);
}

static lava_video *sdl_open(const lava_video_config *config, char *err, size_t err_size)
{
    if (!config || config->width <= 0 || config->height <= 0) {
        lava_fail(err, err_size, "window size %dx%d is not usable",
                  config ? config->width : 0, config ? config->height : 0);
        return NULL;
    }
    /* SDL keeps the system screensaver off while a window is open; a saver, a hack or a
       widget must not. */
    if (config->allow_screensaver || config->foreign_window || config->foreign_root)
        SDL_SetHint(SDL_HINT_VIDEO_ALLOW_SCREENSAVER, "1");
    if (SDL_InitSubSystem(SDL_INIT_VIDEO) != 0) {
        lava_fail(err, err_size, "cannot open a window: %s", SDL_GetError());
        return NULL;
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
        lava_fail(err, err_size, "cannot open a window: no display found (SDL fell back to its "
                  "'%s' video driver; %s)", fallback, why);
        return NULL;
    }
    int x11 = driver && strcmp(driver, "x11") == 0;
    int foreign = config->foreign_window || config->foreign_root;
    /* Xlib's handlers are the process's, so this one covers SDL's own connection too. */
    x_lost_status = config->display_lost_status;
    if (x11)
        XSetIOErrorHandler(on_x_io_error);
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
    if (foreign) {
        if (create_foreign(v, config, err, err_size) != 0) {
            sdl_close(v);
            return NULL;
        }
    } else {
        if (!config->fullscreen && !config->cover_screen)
            fit_software_rasterizer(config->width, config->height);
        if (x11)
            v->xdpy = XOpenDisplay(NULL);
        if ((config->borderless || config->cover_screen) && v->xdpy)
            make_motif_hints_atom(v->xdpy);
        if (config->see_through)
            choose_see_through(v);
        int rc = create_own(v, config, v->argb, err, err_size);
        if (rc != 0 && v->argb) {
            /* The ARGB visual would not do: an opaque window, cut to shape. */
            SDL_SetHint(SDL_HINT_VIDEO_X11_WINDOW_VISUALID, "");
            v->argb = 0;
            int event_base, error_base;
            v->shaped = v->xdpy && XShapeQueryExtension(v->xdpy, &event_base, &error_base);
            rc = create_own(v, config, 0, err, err_size);
        }
        if (rc != 0) {
            sdl_close(v);
            return NULL;
        }
        if (v->xdpy)
            v->xwin = x11_window_of(v->window);
        if (!v->xwin)
            v->shaped = 0;
        if (config->hide_pointer)
            SDL_ShowCursor(SDL_DISABLE);
        v->shown = 1;
    }
    v->told_visible = 1;   /* the core starts out assuming the window is seen */
    if (v->xdpy && v->xwin) {
        /* Added to what this connection already asks of a foreign window (nothing) or of
           ours (nothing: SDL asks on its own connection). */
        XSelectInput(v->xdpy, v->xwin, VisibilityChangeMask | ExposureMask);
        XFlush(v->xdpy);
    }
    SDL_GL_MakeCurrent(v->window, v->gl);

    /* Core contexts need glewExperimental; EGL-backed ones report NO_GLX_DISPLAY yet load
       every pointer, so that code is tolerated. */
    glewExperimental = GL_TRUE;
    GLenum ge = glewInit();
    if (ge != GLEW_OK && ge != GLEW_ERROR_NO_GLX_DISPLAY) {
        lava_fail(err, err_size, "GLEW could not load GL: %s", glewGetErrorString(ge));
        sdl_close(v);
        return NULL;
    }
    if (!glGenVertexArrays || !glCreateShader) {
        lava_fail(err, err_size, "GL 3.3 entry points are missing (context: %s)",
                  (const char *)glGetString(GL_VERSION));
        sdl_close(v);
        return NULL;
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
        sdl_close(v);
        return NULL;
    }
    present_by_copy(v);
    return v;
}

/* ---- Events -------------------------------------------------------------------------------- */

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

static int sdl_button(Uint8 b)
{
    return b == SDL_BUTTON_LEFT ? 1 : b == SDL_BUTTON_MIDDLE ? 2 : b == SDL_BUTTON_RIGHT ? 3 : 0;
}

/* Takes the VisibilityNotify events waiting on our X connection. */
static void read_x_visibility(lava_video *v)
{
    if (!v->xdpy || !v->xwin)
        return;
    while (XPending(v->xdpy)) {
        XEvent ev;
        XNextEvent(v->xdpy, &ev);
        if (ev.type == VisibilityNotify && ev.xvisibility.window == v->xwin) {
            v->obscured = ev.xvisibility.state == VisibilityFullyObscured;
            v->exposed = 1;
        }
        if (ev.type == Expose && ev.xexpose.window == v->xwin)
            v->exposed = 1;
    }
}

/* Writes a VISIBILITY event and returns 1 if the window became seen or unseen since the core
   was last told. */
static int visibility_event(lava_video *v, lava_event *e)
{
    int visible = v->shown && !v->obscured;
    if (visible == v->told_visible)
        return 0;
    v->told_visible = visible;
    e->type = LAVA_EVENT_VISIBILITY;
    e->visible = visible;
    return 1;
}

/* The foreign window: read no input (its owner does), read its size and state once per
   round of polling, since SDL sends no events for it. Once it is gone SDL is not pumped
   again: it would spin on the dead window. */
static int foreign_poll(lava_video *v, lava_event *e)
{
    if (!v->round_checked && !v->gone) {
        v->round_checked = 1;
        XWindowAttributes wa;
        if (!XGetWindowAttributes(v->xdpy, v->xwin, &wa)) {
            v->gone = 1;
        } else {
            if (wa.width != v->fw || wa.height != v->fh) {
                v->fw = wa.width;
                v->fh = wa.height;
                v->pending_resize = 1;
            }
            v->shown = wa.map_state == IsViewable;
            read_x_visibility(v);
            SDL_Event ev;
            while (SDL_PollEvent(&ev))
                if (ev.type == SDL_QUIT)
                    v->gone = 1;
        }
    }
    if (v->gone) {
        /* Said once: the caller reads events until there are none. */
        if (v->gone == 2)
            return 0;
        v->gone = 2;
        e->type = LAVA_EVENT_QUIT;
        return 1;
    }
    if (v->pending_resize) {
        v->pending_resize = 0;
        e->type = LAVA_EVENT_RESIZE;
        e->width = v->fw;
        e->height = v->fh;
        return 1;
    }
    if (visibility_event(v, e))
        return 1;
    v->round_checked = 0;
    return 0;
}

/* The pointer on the screen. X is asked directly where we can: SDL's global state is only
   refreshed by raw device motion, which a warped pointer does not make. */
static void global_pointer(lava_video *v, int *x, int *y)
{
    if (v->xdpy) {
        Window root, child;
        int wx, wy;
        unsigned mask;
        if (XQueryPointer(v->xdpy, DefaultRootWindow(v->xdpy), &root, &child, x, y, &wx, &wy,
                          &mask))
            return;
    }
    SDL_GetGlobalMouseState(x, y);
}

/* Widget: a left press starts moving the window with the pointer (in screen coordinates,
   since the window moves under it); a release with no movement is still a click. */
static int drag_event(lava_video *v, const SDL_Event *ev, lava_event *e)
{
    int gx, gy;
    switch (ev->type) {
    case SDL_MOUSEBUTTONDOWN:
        if (ev->button.button != SDL_BUTTON_LEFT)
            return -1;
        global_pointer(v, &v->drag_gx, &v->drag_gy);
        SDL_GetWindowPosition(v->window, &v->drag_wx, &v->drag_wy);
        v->dragging = 1;
        v->drag_moved = 0;
        return 0;
    case SDL_MOUSEMOTION:
        if (!v->dragging)
            return -1;
        global_pointer(v, &gx, &gy);
        if (abs(gx - v->drag_gx) > DRAG_SLOP || abs(gy - v->drag_gy) > DRAG_SLOP)
            v->drag_moved = 1;
        if (v->drag_moved)
            SDL_SetWindowPosition(v->window, v->drag_wx + gx - v->drag_gx,
                                  v->drag_wy + gy - v->drag_gy);
        return 0;
    case SDL_MOUSEBUTTONUP:
        if (ev->button.button != SDL_BUTTON_LEFT || !v->dragging)
            return -1;
        v->dragging = 0;
        if (!v->drag_moved) {
            e->type = LAVA_EVENT_BUTTON_UP;
            e->button = 1;
            e->x = ev->button.x;
            e->y = ev->button.y;
            return 1;
        }
        e->type = LAVA_EVENT_MOVED;
        SDL_GetWindowPosition(v->window, &e->x, &e->y);
        return 1;
    default:
        return -1;
    }
}

static int sdl_poll_event(lava_video *v, lava_event *e)
{
    memset(e, 0, sizeof *e);
    if (v->foreign)
        return foreign_poll(v, e);
    SDL_Event ev;
    while (SDL_PollEvent(&ev)) {
        memset(e, 0, sizeof *e);
        if (v->drag_moves) {
            int r = drag_event(v, &ev, e);
            if (r >= 0) {
                if (r == 1)
                    return 1;
                continue;
            }
        }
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
        case SDL_MOUSEBUTTONDOWN:
        case SDL_MOUSEBUTTONUP:
            e->button = sdl_button(ev.button.button);
            if (!e->button)
                break;
            e->type = ev.type == SDL_MOUSEBUTTONDOWN ? LAVA_EVENT_BUTTON : LAVA_EVENT_BUTTON_UP;
            e->x = ev.button.x;
            e->y = ev.button.y;
            return 1;
        case SDL_MOUSEMOTION:
            e->x = ev.motion.x;
            e->y = ev.motion.y;
            e->dx = (float)ev.motion.xrel;
            e->dy = (float)ev.motion.yrel;
            if (ev.motion.state & SDL_BUTTON_LMASK)
                e->button = 1;
            else if (ev.motion.state & SDL_BUTTON_RMASK)
                e->button = 3;
            e->type = e->button ? LAVA_EVENT_DRAG : LAVA_EVENT_MOTION;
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
                v->shape_valid = 0;
                return 1;
            case SDL_WINDOWEVENT_MOVED:
                if (v->dragging)
                    break;     /* reported once, when the drag ends */
                e->type = LAVA_EVENT_MOVED;
                e->x = ev.window.data1;
                e->y = ev.window.data2;
                return 1;
            case SDL_WINDOWEVENT_HIDDEN:
            case SDL_WINDOWEVENT_MINIMIZED:
                v->shown = 0;
                if (visibility_event(v, e))
                    return 1;
                break;
            case SDL_WINDOWEVENT_SHOWN:
            case SDL_WINDOWEVENT_RESTORED:
            case SDL_WINDOWEVENT_MAXIMIZED:
                v->shown = 1;
                if (visibility_event(v, e))
                    return 1;
                break;
            default:
                break;
            }
            break;
        default:
            break;
        }
    }
    memset(e, 0, sizeof *e);
    read_x_visibility(v);
    return visibility_event(v, e);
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

/* Does the lamp's outline need computing again (first frame, new size, theme or view)? */
static int shape_stale(const lava_video *v, const lava_scene *s, int w, int h)
{
    int overlay = s->overlay_text && s->overlay_text[0];
    return !v->shape_valid || v->shape_w != w || v->shape_h != h || v->shape_overlay != overlay ||
           v->shape_serial != s->lamp_serial ||
           memcmp(v->shape_view, s->view, sizeof v->shape_view) != 0 ||
           memcmp(v->shape_proj, s->projection, sizeof v->shape_proj) != 0;
}

/* Cuts the window to the lamp: the scene drawn once with a transparent clear and no table,
   its alpha read back and turned into one rectangle per run of covered pixels in each row.
   Done only when the outline can have changed, not every frame. */
static void update_shape(lava_video *v, const lava_scene *scene, int w, int h)
{
    if (!shape_stale(v, scene, w, h))
        return;
    v->shape_valid = 1;
    v->shape_w = w;
    v->shape_h = h;
    v->shape_overlay = scene->overlay_text && scene->overlay_text[0];
    v->shape_serial = scene->lamp_serial;
    memcpy(v->shape_view, scene->view, sizeof v->shape_view);
    memcpy(v->shape_proj, scene->projection, sizeof v->shape_proj);
    if (v->shape_overlay) {
        /* Text (a menu, the frame rate) sits outside the lamp: show the whole window. */
        XShapeCombineMask(v->xdpy, v->xwin, ShapeBounding, 0, 0, None, ShapeSet);
        XFlush(v->xdpy);
        return;
    }
    if (!v->fbo)
        return;
    size_t need = (size_t)w * (size_t)h * 4;
    if (need > v->shape_capacity) {
        unsigned char *p = realloc(v->shape_pixels, need);
        if (!p)
            return;
        v->shape_pixels = p;
        v->shape_capacity = need;
    }
    lava_scene outline = *scene;
    outline.transparent = 1;
    outline.overlay_text = NULL;
    char err[256];
    glBindFramebuffer(GL_FRAMEBUFFER, v->fbo);
    if (lava_render_draw(v->render, &outline, w, h, err, sizeof err) != 0) {
        glBindFramebuffer(GL_FRAMEBUFFER, 0);
        return;
    }
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, v->shape_pixels);
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    size_t count = 0;
    for (int row = 0; row < h; row++) {
        /* GL rows start at the bottom, X rows at the top. */
        const unsigned char *px = v->shape_pixels + (size_t)(h - 1 - row) * (size_t)w * 4;
        int x = 0;
        while (x < w) {
            while (x < w && px[(size_t)x * 4 + 3] < SHAPE_ALPHA_MIN)
                x++;
            int start = x;
            while (x < w && px[(size_t)x * 4 + 3] >= SHAPE_ALPHA_MIN)
                x++;
            if (x == start)
                break;
            if (count == v->rect_capacity) {
                size_t cap = v->rect_capacity ? v->rect_capacity * 2 : 1024;
                XRectangle *r = realloc(v->rects, cap * sizeof *r);
                if (!r)
                    return;
                v->rects = r;
                v->rect_capacity = cap;
            }
            v->rects[count++] = (XRectangle){ (short)start, (short)row,
                                              (unsigned short)(x - start), 1 };
        }
    }
    XShapeCombineRectangles(v->xdpy, v->xwin, ShapeBounding, 0, 0, v->rects, (int)count,
                            ShapeSet, YXBanded);
    XFlush(v->xdpy);
}

static int sdl_draw(lava_video *v, const lava_scene *scene, char *err, size_t err_size)
{
    int w, h;
    sdl_get_size(v, &w, &h);
    if (w <= 0 || h <= 0 || v->gone)
        return 0;
    if (v->copy_sub && (w != v->drawn_w || h != v->drawn_h || copy_failed)) {
        copy_failed = 0;
        v->swaps_left = 2;
    }
    /* Only the widget's outline pass needs a framebuffer of ours. */
    if (v->shaped && ensure_fbo(v, w, h) == 0)
        update_shape(v, scene, w, h);
    /* The renderer composes the frame in its own framebuffer and ends with one copy into
       the window's buffer, so even a single-buffered window never shows a frame half drawn
       (and no second full-window copy is needed here). */
    glBindFramebuffer(GL_FRAMEBUFFER, 0);
    glDrawBuffer(v->single_buffer ? GL_FRONT : GL_BACK);
    int rc;
    if (v->argb) {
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
            const int all[4] = { 0, 0, v->drawn_w, v->drawn_h };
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
    SDL_SetWindowFullscreen(v->window, on ? SDL_WINDOW_FULLSCREEN_DESKTOP : 0);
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
    if (!v->foreign)
        SDL_SetWindowAlwaysOnTop(v->window, on ? SDL_TRUE : SDL_FALSE);
}

/* The overlay text's layout, as render.c's draw_text lays it out: a scale of 1 + the short
   side / 400, a margin of 4 and a line pitch of the glyph height + 2, in scaled pixels. */
static int sdl_text_line_at(lava_video *v, int x, int y)
{
    int w, h;
    sdl_get_size(v, &w, &h);
    int scale = 1 + (w < h ? w : h) / 400;
    int top = 4 * scale, pitch = (LAVA_FONT_H + 2) * scale;
    if (x < 0 || x >= w || y < top)
        return -1;
    return (y - top) / pitch;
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
    .get_position = sdl_get_position,
    .set_on_top = sdl_set_on_top,
    .text_line_at = sdl_text_line_at,
};
