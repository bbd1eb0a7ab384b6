/* The SDL video module's X11 side: X errors, someone else's window (xscreensaver's, or the
   root), the widget's see-through background (ARGB visual or XShape outline), showing frames
   by copying on software GL, and visibility read from our own X connection. */
#include "platform_sdl_internal.h"
#include "lavalamp/error.h"

/* ---- X errors ------------------------------------------------------------------------------ */

/* Xlib's default handler exits on any error. Drawing into someone else's window, errors are
   how we learn that it went away (BadWindow, BadDrawable from a swap): count them, and let
   the next XGetWindowAttributes decide. The handler is process-wide, as Xlib's is. */
static volatile int x_errors;

/* lava_sdl_present_by_copy's: the handler it replaced, and a copy the X server refused. */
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

/* The status on_x_io_error ends with; on X11 it becomes Xlib's I/O error handler. */
void lava_sdl_x11_on_lost(int status, int x11)
{
    x_lost_status = status;
    if (x11)
        XSetIOErrorHandler(on_x_io_error);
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

/* ---- Someone else's window ------------------------------------------------------------------ */

/* The root window on one monitor: with several, the lamp goes in that monitor's part. */
static int choose_region(lava_video *v, int monitor, char *err, size_t err_size)
{
    SDL_Rect monitors[LAVA_SDL_MAX_MONITORS];
    int n = lava_sdl_monitors(v->xdpy, monitors, LAVA_SDL_MAX_MONITORS);
    v->monitors = n;
    if (n > 0 && monitor >= n) {
        lava_fail(err, err_size, "--monitor %d: this screen has %d monitor%s (0..%d)", monitor,
                  n, n == 1 ? "" : "s", n - 1);
        return -1;
    }
    if (n < 2)
        return 0;
    SDL_Rect root = {0, 0, v->root_w, v->root_h}, part;
    if (!SDL_IntersectRect(&monitors[monitor], &root, &part))
        return 0;
    v->has_region = 1;
    v->region = part;
    v->fw = part.w;
    v->fh = part.h;
    return 0;
}

/* Someone else's window. SDL must be told it is a GL window before it wraps it, and the
   context must use the window's own visual: a core request picks an FBConfig that may not
   match it (BadMatch), a legacy one does not (a 4.x compatibility context on Mesa). */
int lava_sdl_create_foreign(lava_video *v, const lava_video_config *config, char *err,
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
    /* GL cannot draw into it: SDL's attempt ends in an X error (BadGC, BadMatch). */
    if (wa.class == InputOnly) {
        lava_fail(err, err_size, "X window 0x%lx is input-only: nothing can be drawn in it",
                  (unsigned long)v->xwin);
        return -1;
    }
    v->foreign = 1;
    v->fw = v->root_w = wa.width;
    v->fh = v->root_h = wa.height;
    if (config->foreign_root && !config->foreign_window && config->monitor >= 0 &&
        choose_region(v, config->monitor, err, err_size) != 0)
        return -1;
    lava_sdl_fit_software_rasterizer(wa.width, wa.height);
    v->shown = wa.map_state == IsViewable;

    SDL_SetHint(SDL_HINT_VIDEO_FOREIGN_WINDOW_OPENGL, "1");
    SDL_GL_ResetAttributes();
    lava_sdl_base_attributes(0);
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

/* ---- Monitors ------------------------------------------------------------------------------ */

static int monitor_before(const XRRMonitorInfo *a, const XRRMonitorInfo *b)
{
    if (a->primary != b->primary)
        return a->primary;
    return a->x != b->x ? a->x < b->x : a->y < b->y;
}

int lava_sdl_monitors(Display *d, SDL_Rect *out, int max)
{
    int n = 0, event_base, error_base, major = 0, minor = 0;
    if (d && XRRQueryExtension(d, &event_base, &error_base) &&
        XRRQueryVersion(d, &major, &minor) && (major > 1 || (major == 1 && minor >= 5))) {
        int count = 0;
        XRRMonitorInfo *m = XRRGetMonitors(d, DefaultRootWindow(d), True, &count);
        for (int i = 1; m && i < count; i++)          /* insertion sort: a handful */
            for (int k = i; k > 0 && monitor_before(&m[k], &m[k - 1]); k--) {
                XRRMonitorInfo t = m[k];
                m[k] = m[k - 1];
                m[k - 1] = t;
            }
        for (int i = 0; m && i < count && n < max; i++)
            if (m[i].width > 0 && m[i].height > 0)
                out[n++] = (SDL_Rect){m[i].x, m[i].y, m[i].width, m[i].height};
        if (m)
            XRRFreeMonitors(m);
    }
    if (n > 0)
        return n;
    int displays = SDL_GetNumVideoDisplays();
    for (int i = 0; i < displays && n < max; i++)
        if (SDL_GetDisplayBounds(i, &out[n]) == 0)
            n++;
    return n;
}

/* ---- The desk widget's place among the windows --------------------------------------------- */

/* The widget's window type: a desktop window (drawn on the desktop, below every other
   window, left in place by "show desktop") or, on top, a dock (above other windows, also
   left by "show desktop"), as desk widgets (conky, gkrellm) ask. */
static void widget_type(Display *d, Window w, int on_top)
{
    Atom type = XInternAtom(d, on_top ? "_NET_WM_WINDOW_TYPE_DOCK" : "_NET_WM_WINDOW_TYPE_DESKTOP",
                            False);
    XChangeProperty(d, w, XInternAtom(d, "_NET_WM_WINDOW_TYPE", False), XA_ATOM, 32,
                    PropModeReplace, (unsigned char *)&type, 1);
}

void lava_sdl_desk_widget_hints(lava_video *v, int on_top)
{
    Display *d = v->xdpy;
    if (!d || !v->xwin)
        return;
    widget_type(d, v->xwin, on_top);
    Atom state = XInternAtom(d, "_NET_WM_STATE", False);
    Atom atoms[5];
    int n = 0;
    atoms[n++] = XInternAtom(d, "_NET_WM_STATE_SKIP_TASKBAR", False);
    atoms[n++] = XInternAtom(d, "_NET_WM_STATE_SKIP_PAGER", False);
    atoms[n++] = XInternAtom(d, "_NET_WM_STATE_STICKY", False);
    atoms[n++] = XInternAtom(d, on_top ? "_NET_WM_STATE_ABOVE" : "_NET_WM_STATE_BELOW", False);
    /* Replaced whole: what SDL set (ABOVE, SKIP_TASKBAR) is among these. */
    XChangeProperty(d, v->xwin, state, XA_ATOM, 32, PropModeReplace, (unsigned char *)atoms, n);
    unsigned long all = 0xFFFFFFFFul;
    XChangeProperty(d, v->xwin, XInternAtom(d, "_NET_WM_DESKTOP", False), XA_CARDINAL, 32,
                    PropModeReplace, (unsigned char *)&all, 1);
    XFlush(d);
}

/* EWMH: a mapped window's state is changed by asking the window manager (a client message
   to the root), 1 to add, 0 to remove. */
static void ask_state(Display *d, Window w, const char *name, int add)
{
    XEvent e;
    memset(&e, 0, sizeof e);
    e.xclient.type = ClientMessage;
    e.xclient.window = w;
    e.xclient.message_type = XInternAtom(d, "_NET_WM_STATE", False);
    e.xclient.format = 32;
    e.xclient.data.l[0] = add ? 1 : 0;
    e.xclient.data.l[1] = (long)XInternAtom(d, name, False);
    e.xclient.data.l[3] = 1; /* from an application */
    XSendEvent(d, DefaultRootWindow(d), False,
               SubstructureRedirectMask | SubstructureNotifyMask, &e);
}

void lava_sdl_ask_fullscreen(lava_video *v, int on)
{
    if (!v->xdpy || !v->xwin)
        return;
    ask_state(v->xdpy, v->xwin, "_NET_WM_STATE_FULLSCREEN", on);
    XFlush(v->xdpy);
}

/* ---- The widget's see-through background ---------------------------------------------------- */

/* Is a compositing manager running (so an ARGB window shows the desktop through)? */
static int have_compositor(Display *d)
{
    char name[32];
    snprintf(name, sizeof name, "_NET_WM_CM_S%d", DefaultScreen(d));
    return XGetSelectionOwner(d, XInternAtom(d, name, False)) != None;
}

/* Widget background: an ARGB visual under a compositor (SDL is told to use it), else the
   window is shaped to the lamp once it exists. */
void lava_sdl_choose_see_through(lava_video *v)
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

void lava_sdl_follow_compositor(lava_video *v)
{
    if (!v->argb || !v->xdpy || !v->xwin)
        return;
    Uint32 now = SDL_GetTicks();
    if (v->compositor_checked && now - v->compositor_checked < 1000)
        return;
    v->compositor_checked = now;
    int gone = !have_compositor(v->xdpy);
    if (gone == v->compositor_gone)
        return;
    v->compositor_gone = gone;
    int event_base, error_base;
    int shape = XShapeQueryExtension(v->xdpy, &event_base, &error_base);
    v->shaped = gone && shape;
    v->input_shaped = !gone && shape;
    v->shape_valid = 0;
    /* The other kind's cut is taken off: the whole window again. */
    XShapeCombineMask(v->xdpy, v->xwin, gone ? ShapeInput : ShapeBounding, 0, 0, None, ShapeSet);
    XFlush(v->xdpy);
}

/* SDL marks a borderless window for the window manager (Motif hints: no decorations) only
   when the hints' atom already exists, as a running manager makes it; otherwise a manager
   started later would decorate it. The atom is made first, so that SDL's hints are on the
   window before it is mapped. */
void lava_sdl_motif_hints_atom(Display *d)
{
    XInternAtom(d, "_MOTIF_WM_HINTS", False);
    XSync(d, False);
}

Window lava_sdl_x11_window_of(SDL_Window *w)
{
    SDL_SysWMinfo info;
    SDL_VERSION(&info.version);
    if (SDL_GetWindowWMInfo(w, &info) && info.subsystem == SDL_SYSWM_X11)
        return info.info.x11.window;
    return None;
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

/* Cuts the window (or, under a compositor, its input) to the lamp: the scene drawn once with
   a transparent clear and no table,
   its alpha read back and turned into one rectangle per run of covered pixels in each row.
   Done only when the outline can have changed, not every frame. */
void lava_sdl_update_shape(lava_video *v, const lava_scene *scene, int w, int h)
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
    /* Cut to the lamp where nothing shows through; under a compositor only the input is. */
    int kind = v->shaped ? ShapeBounding : ShapeInput;
    if (v->shape_overlay) {
        /* Text (a menu, the frame rate) sits outside the lamp: show the whole window. */
        XShapeCombineMask(v->xdpy, v->xwin, kind, 0, 0, None, ShapeSet);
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
    XShapeCombineRectangles(v->xdpy, v->xwin, kind, 0, 0, v->rects, (int)count, ShapeSet,
                            YXBanded);
    XFlush(v->xdpy);
}

/* ---- Showing frames by copying (software GL) ---------------------------------------------- */

/* On a software rasteriser (Mesa's llvmpipe, softpipe) every pixel a swap shows is copied by
   the CPU, a whole window each frame though only the wax moved. There, when GLX offers
   glXCopySubBufferMESA, a frame is shown by copying only the rectangle the renderer changed
   from the back buffer to the window; the back buffer is never swapped, so it keeps the
   last frame (the extension leaves it as it was) and the renderer too copies only what
   changed into it. Anything that may have cost the window its pixels (Expose, a change of
   visibility) makes the next present copy all. Not for GPUs: a swap is no copy there, and
   this one would not wait for the display's refresh.
   Mesa's software GLX learns the window's size only at a swap, so around a change of size
   frames are swapped (see sdl_present in platform_sdl.c); a copy that still missed the size
   (a resize in flight) fails in the X server (BadValue), and that error is taken here
   instead of ending the program: the next frames are swapped and copy everything. */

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

void lava_sdl_present_by_copy(lava_video *v)
{
    if (v->single_buffer || !v->xdpy || !v->xwin || v->has_region)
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

void lava_sdl_region_start(lava_video *v)
{
    if (!v->has_region)
        return;
    Display *d = glXGetCurrentDisplay();
    const char *ext = d ? glXQueryExtensionsString(d, DefaultScreen(d)) : NULL;
    void (*f)(void) = ext && strstr(ext, "GLX_MESA_copy_sub_buffer")
                          ? glXGetProcAddressARB((const GLubyte *)"glXCopySubBufferMESA")
                          : NULL;
    if (!f || v->single_buffer) {
        /* A swap would show this process's whole buffer over the other monitors' lamps. */
        v->has_region = 0;
        v->monitors = 1;
        v->fw = v->root_w;
        v->fh = v->root_h;
        return;
    }
    if (!copy_handler_set) {
        x_error_before = XSetErrorHandler(on_copy_error);
        copy_handler_set = 1;
    }
    v->copy_sub = (void (*)(Display *, GLXDrawable, int, int, int, int))f;
    v->exposed = 1;
    v->swaps_left = 0;   /* never swapped: a swap shows the whole root */
    lava_render_keep_target(v->render, 1);
    lava_render_set_target_origin(v->render, v->region.x,
                                  v->root_h - v->region.y - v->region.h);
}

/* Present-by-copy: a change of size or a copy the server refused makes the next two
   frames swapped (see sdl_present in platform_sdl.c). */
void lava_sdl_copy_check(lava_video *v, int w, int h)
{
    if (v->copy_sub && (w != v->drawn_w || h != v->drawn_h || copy_failed)) {
        copy_failed = 0;
        if (v->has_region)
            v->exposed = 1;   /* copied whole, never swapped */
        else
            v->swaps_left = 2;
    }
}

/* On close: the X error handler present-by-copy replaced is put back. */
void lava_sdl_copy_end(lava_video *v)
{
    if (v->copy_sub && copy_handler_set) {
        XSetErrorHandler(x_error_before);
        copy_handler_set = 0;
        x_error_before = NULL;
    }
}

/* ---- Visibility ----------------------------------------------------------------------------- */

/* Takes the VisibilityNotify events waiting on our X connection. */
void lava_sdl_read_visibility(lava_video *v)
{
    if (!v->xdpy || !v->xwin)
        return;
    while (XPending(v->xdpy)) {
        XEvent ev;
        XNextEvent(v->xdpy, &ev);
        if (ev.type == VisibilityNotify && ev.xvisibility.window == v->xwin) {
            v->obscured = ev.xvisibility.state == VisibilityFullyObscured;
            v->exposed = v->expose_untold = 1;
        }
        if (ev.type == Expose && ev.xexpose.window == v->xwin)
            v->exposed = v->expose_untold = 1;
    }
}
