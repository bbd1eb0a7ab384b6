/* A small Xlib tool for the desktop tests: makes, resizes and destroys windows, sends keys and
   pointer motion, takes screenshots as PNG and checks one against a headless reference. */
#include <X11/Xlib.h>
#include <X11/Xutil.h>
#include <X11/Xatom.h>
#include <X11/extensions/shape.h>
#include <X11/extensions/Xrandr.h>
#include <errno.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "image.h"

static int usage(void)
{
    fprintf(stderr,
            "usage: xtool create WxH [TITLE]     make and map a window, print its id, hold it\n"
            "       xtool create-input-only WxH  the same, an InputOnly window (GL cannot draw)\n"
            "       xtool input-shape ID         its input shape: rectangles, extents\n"
            "                                   until killed\n"
            "       xtool resize ID W H | destroy ID | unmap ID | map ID\n"
            "       xtool key ID KEYSYM          send a key press and release (e.g. t, Escape)\n"
            "       xtool warp X Y               move the pointer to X,Y on the screen\n"
            "       xtool button ID N X Y        click button N at X,Y of the window\n"
            "       xtool drag ID X0 Y0 X1 Y1    left-drag from X0,Y0 to X1,Y1 of the window\n"
            "       xtool snap ID|root OUT.png [WxH+X+Y]  screenshot of a window (or part)\n"
            "       xtool pixels FILE.png X Y... print the colour of each pixel, one a line\n"
            "       xtool lamp SHOT.png REF.png  is the lamp of REF where it should be in SHOT?\n"
            "       xtool diff A.png B.png TOL   count the pixels differing by more than TOL\n"
            "       xtool xft-dpi DPI            the desktop's Xft.dpi resource (192: a 2x screen)\n"
            "       xtool show-desktop 1|0       ask the window manager to show the desktop\n"
            "                                   (hide the windows) or not (EWMH)\n"
            "       xtool monitors WxH+X+Y...    split the screen into these RandR monitors\n"
            "                                   (the first takes the screen's output)\n");
    return 2;
}

static int errors;

static int on_error(Display *d, XErrorEvent *e)
{
    char text[256];
    XGetErrorText(d, e->error_code, text, sizeof text);
    fprintf(stderr, "xtool: X error: %s\n", text);
    errors++;
    return 0;
}

static Display *open_display(void)
{
    Display *d = XOpenDisplay(NULL);
    if (!d) {
        fprintf(stderr, "xtool: cannot open display '%s'\n", getenv("DISPLAY") ? getenv("DISPLAY") : "");
        exit(1);
    }
    XSetErrorHandler(on_error);
    return d;
}

static Window parse_window(Display *d, const char *s)
{
    if (strcmp(s, "root") == 0)
        return DefaultRootWindow(d);
    char *end;
    errno = 0;
    unsigned long id = strtoul(s, &end, 0);
    if (*end || errno || !id) {
        fprintf(stderr, "xtool: '%s' is not a window id\n", s);
        exit(2);
    }
    return (Window)id;
}

static volatile sig_atomic_t stop;

static void on_signal(int sig)
{
    (void)sig;
    stop = 1;
}

static int create(const char *size, const char *title, int input_only)
{
    unsigned w, h;
    if (sscanf(size, "%ux%u", &w, &h) != 2 || !w || !h)
        return usage();
    Display *d = open_display();
    XSetWindowAttributes wa = { .background_pixel = BlackPixel(d, DefaultScreen(d)),
                                .event_mask = StructureNotifyMask };
    /* An input-only window takes no background: only its event mask is set. */
    Window win = XCreateWindow(d, DefaultRootWindow(d), 0, 0, w, h, 0,
                               input_only ? 0 : CopyFromParent,
                               input_only ? InputOnly : InputOutput, CopyFromParent,
                               input_only ? CWEventMask : CWBackPixel | CWEventMask, &wa);
    XStoreName(d, win, title ? title : "xtool");
    XMapWindow(d, win);
    XEvent ev;
    do
        XNextEvent(d, &ev);
    while (ev.type != MapNotify);
    printf("0x%lx\n", (unsigned long)win);
    fflush(stdout);
    struct sigaction sa = { .sa_handler = on_signal };
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    /* Hold the window until killed; the server destroys it when we disconnect (the server
       may already be gone then, so no goodbye is said to it). */
    while (!stop)
        pause();
    return 0;
}

/* Prints a window's input shape: how many rectangles and the extents they span. */
static int input_shape(const char *id)
{
    Display *d = open_display();
    Window win = parse_window(d, id);
    int count = 0, ordering = 0;
    XRectangle *r = XShapeGetRectangles(d, win, ShapeInput, &count, &ordering);
    int x0 = 1 << 30, y0 = 1 << 30, x1 = -(1 << 30), y1 = -(1 << 30);
    for (int i = 0; i < count; i++) {
        x0 = r[i].x < x0 ? r[i].x : x0;
        y0 = r[i].y < y0 ? r[i].y : y0;
        x1 = r[i].x + r[i].width > x1 ? r[i].x + r[i].width : x1;
        y1 = r[i].y + r[i].height > y1 ? r[i].y + r[i].height : y1;
    }
    if (count)
        printf("%d rectangles, %dx%d+%d+%d\n", count, x1 - x0, y1 - y0, x0, y0);
    else
        printf("0 rectangles\n");
    if (r)
        XFree(r);
    return 0;
}

/* part: "WxH+X+Y" of the window, or NULL for all of it. */
static int snap(const char *id, const char *out, const char *part)
{
    Display *d = open_display();
    Window win = parse_window(d, id);
    XWindowAttributes wa;
    if (!XGetWindowAttributes(d, win, &wa)) {
        fprintf(stderr, "xtool: no window %s\n", id);
        return 1;
    }
    int x0 = 0, y0 = 0;
    if (part) {
        unsigned w, h;
        if (sscanf(part, "%ux%u+%d+%d", &w, &h, &x0, &y0) != 4 || x0 < 0 || y0 < 0 ||
            x0 + (int)w > wa.width || y0 + (int)h > wa.height) {
            fprintf(stderr, "xtool: %s: expected WxH+X+Y inside the window\n", part);
            return 1;
        }
        wa.width = (int)w;
        wa.height = (int)h;
    }
    XImage *img = XGetImage(d, win, x0, y0, (unsigned)wa.width, (unsigned)wa.height, AllPlanes,
                            ZPixmap);
    if (!img) {
        fprintf(stderr, "xtool: cannot read window %s\n", id);
        return 1;
    }
    unsigned char *rgb = malloc((size_t)wa.width * (size_t)wa.height * 3);
    if (!rgb)
        return 1;
    unsigned long rm = img->red_mask, gm = img->green_mask, bm = img->blue_mask;
    int rs = __builtin_ctzl(rm), gs = __builtin_ctzl(gm), bs = __builtin_ctzl(bm);
    for (int y = 0; y < wa.height; y++)
        for (int x = 0; x < wa.width; x++) {
            unsigned long p = XGetPixel(img, x, y);
            unsigned char *o = rgb + ((size_t)y * (size_t)wa.width + (size_t)x) * 3;
            o[0] = (unsigned char)((p & rm) >> rs);
            o[1] = (unsigned char)((p & gm) >> gs);
            o[2] = (unsigned char)((p & bm) >> bs);
        }
    XDestroyImage(img);
    char err[4096];
    int rc = lava_image_write_png(out, rgb, wa.width, wa.height, err, sizeof err);
    if (rc != 0)
        fprintf(stderr, "xtool: %s\n", err);
    free(rgb);
    XCloseDisplay(d);
    return rc == 0 ? 0 : 1;
}

static int key(const char *id, const char *name)
{
    Display *d = open_display();
    Window win = parse_window(d, id);
    KeySym sym = XStringToKeysym(name);
    KeyCode code = sym == NoSymbol ? 0 : XKeysymToKeycode(d, sym);
    if (!code) {
        fprintf(stderr, "xtool: no key '%s'\n", name);
        return 2;
    }
    XSetInputFocus(d, win, RevertToPointerRoot, CurrentTime);
    XKeyEvent ev = { .display = d, .window = win, .root = DefaultRootWindow(d),
                     .subwindow = None, .time = CurrentTime, .same_screen = True,
                     .keycode = code };
    ev.type = KeyPress;
    XSendEvent(d, win, True, KeyPressMask, (XEvent *)&ev);
    ev.type = KeyRelease;
    XSendEvent(d, win, True, KeyReleaseMask, (XEvent *)&ev);
    XSync(d, False);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

static int warp(int x, int y)
{
    Display *d = open_display();
    XWarpPointer(d, None, DefaultRootWindow(d), 0, 0, 0, 0, x, y);
    XSync(d, False);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

/* A button press or release as the X server would send it to the window at x, y. */
static void send_button(Display *d, Window win, int type, unsigned button, int x, int y)
{
    int rx, ry;
    Window child;
    XTranslateCoordinates(d, win, DefaultRootWindow(d), x, y, &rx, &ry, &child);
    XButtonEvent ev = { .type = type, .display = d, .window = win,
                        .root = DefaultRootWindow(d), .subwindow = None, .time = CurrentTime,
                        .x = x, .y = y, .x_root = rx, .y_root = ry, .button = button,
                        .same_screen = True,
                        .state = type == ButtonRelease ? Button1Mask << (button - 1) : 0 };
    XSendEvent(d, win, True, type == ButtonPress ? ButtonPressMask : ButtonReleaseMask,
               (XEvent *)&ev);
    XSync(d, False);
}

/* Moves the real pointer to x, y of the window (the server then reports the motion). */
static void warp_in(Display *d, Window win, int x, int y)
{
    XWarpPointer(d, None, win, 0, 0, 0, 0, x, y);
    XSync(d, False);
}

static int button(const char *id, int n, int x, int y)
{
    Display *d = open_display();
    Window win = parse_window(d, id);
    warp_in(d, win, x, y);
    send_button(d, win, ButtonPress, (unsigned)n, x, y);
    send_button(d, win, ButtonRelease, (unsigned)n, x, y);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

/* Left-drag from x0, y0 to x1, y1 of the window, in a few steps, as a hand would. */
static int drag(const char *id, int x0, int y0, int x1, int y1)
{
    Display *d = open_display();
    Window win = parse_window(d, id);
    warp_in(d, win, x0, y0);
    send_button(d, win, ButtonPress, 1, x0, y0);
    int rx0, ry0, rx, ry;
    Window child;
    XTranslateCoordinates(d, win, DefaultRootWindow(d), x0, y0, &rx0, &ry0, &child);
    for (int i = 1; i <= 4; i++) {
        usleep(50000);
        /* In root coordinates: the window may already have moved under the pointer. */
        XWarpPointer(d, None, DefaultRootWindow(d), 0, 0, 0, 0, rx0 + (x1 - x0) * i / 4,
                     ry0 + (y1 - y0) * i / 4);
        XSync(d, False);
    }
    usleep(100000);
    XQueryPointer(d, win, &child, &child, &rx, &ry, &x1, &y1, &(unsigned){0});
    send_button(d, win, ButtonRelease, 1, x1, y1);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

static int resize_or_destroy(const char *what, const char *id, const char *w, const char *h)
{
    Display *d = open_display();
    Window win = parse_window(d, id);
    if (strcmp(what, "destroy") == 0)
        XDestroyWindow(d, win);
    else if (strcmp(what, "unmap") == 0)
        XUnmapWindow(d, win);
    else if (strcmp(what, "map") == 0)
        XMapWindow(d, win);
    else
        XResizeWindow(d, win, (unsigned)atoi(w), (unsigned)atoi(h));
    XSync(d, False);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

static int differs(const unsigned char *a, const unsigned char *b, int tolerance)
{
    for (int i = 0; i < 3; i++)
        if (abs(a[i] - b[i]) > tolerance)
            return 1;
    return 0;
}

/* SHOT shows REF's lamp: the background colour where REF has nothing (its top corners and
   the column above the lamp), and along a column just right of the lamp's axis (clear of the
   glass highlight on the left) most of REF's glass, liquid, base and cap pixels, within a
   tolerance. Wax moves, so not every pixel can match; the bottle does not. */
static int lamp(const char *shot_path, const char *ref_path)
{
    unsigned char *shot, *ref;
    int sw, sh, rw, rh;
    char err[4096];
    if (lava_image_read_png(shot_path, &shot, &sw, &sh, err, sizeof err) != 0 ||
        lava_image_read_png(ref_path, &ref, &rw, &rh, err, sizeof err) != 0) {
        fprintf(stderr, "xtool: %s\n", err);
        return 1;
    }
    if (sw != rw || sh != rh) {
        printf("size %dx%d, reference %dx%d\n", sw, sh, rw, rh);
        return 1;
    }
#define PX(img, x, y) ((img) + ((size_t)(y) * (size_t)sw + (size_t)(x)) * 3)
    const unsigned char *bg = PX(ref, 2, 2);
    int ok = 1;
    const int corners[2][2] = { {2, 2}, {sw - 3, 2} };
    for (int i = 0; i < 2; i++) {
        const unsigned char *p = PX(shot, corners[i][0], corners[i][1]);
        if (differs(p, bg, 6)) {
            printf("corner %d,%d is #%02x%02x%02x, the background is #%02x%02x%02x\n",
                   corners[i][0], corners[i][1], p[0], p[1], p[2], bg[0], bg[1], bg[2]);
            ok = 0;
        }
    }
    int x = sw / 2 + sw / 60 + 1, lamp_px = 0, matched = 0, top = -1, above = 0, above_bg = 0;
    for (int y = 0; y < sh; y++) {
        const unsigned char *r = PX(ref, x, y), *s = PX(shot, x, y);
        if (differs(r, bg, 12)) {
            if (top < 0)
                top = y;
            lamp_px++;
            matched += !differs(r, s, 32);
        }
    }
    for (int y = 0; top > 8 && y < top - 4; y++) {
        above++;
        above_bg += !differs(PX(shot, x, y), bg, 6);
    }
    printf("column x=%d: %d of %d lamp pixels match the reference; %d of %d background "
           "pixels above the lamp\n", x, matched, lamp_px, above_bg, above);
    if (lamp_px < sh / 8 || matched * 10 < lamp_px * 7 || above_bg * 10 < above * 9)
        ok = 0;
    free(shot);
    free(ref);
    return ok ? 0 : 1;
}

/* Prints "#rrggbb" for each X Y pair of a PNG, one per line. */
static int pixels(const char *path, int n, char **xy)
{
    unsigned char *rgb;
    int w, h;
    char err[4096];
    if (lava_image_read_png(path, &rgb, &w, &h, err, sizeof err) != 0) {
        fprintf(stderr, "xtool: %s\n", err);
        return 1;
    }
    for (int i = 0; i + 1 < n; i += 2) {
        int x = atoi(xy[i]), y = atoi(xy[i + 1]);
        if (x < 0 || y < 0 || x >= w || y >= h) {
            fprintf(stderr, "xtool: %d,%d is outside the %dx%d image\n", x, y, w, h);
            free(rgb);
            return 1;
        }
        const unsigned char *p = rgb + ((size_t)y * (size_t)w + (size_t)x) * 3;
        printf("#%02x%02x%02x\n", p[0], p[1], p[2]);
    }
    free(rgb);
    return 0;
}

/* Prints how many pixels of two same-sized PNGs differ by more than `tolerance` in a channel. */
static int diff(const char *a_path, const char *b_path, int tolerance)
{
    unsigned char *a, *b;
    int aw, ah, bw, bh;
    char err[4096];
    if (lava_image_read_png(a_path, &a, &aw, &ah, err, sizeof err) != 0) {
        fprintf(stderr, "xtool: %s\n", err);
        return 1;
    }
    if (lava_image_read_png(b_path, &b, &bw, &bh, err, sizeof err) != 0) {
        fprintf(stderr, "xtool: %s\n", err);
        free(a);
        return 1;
    }
    int status = 0;
    if (aw != bw || ah != bh) {
        fprintf(stderr, "xtool: %dx%d against %dx%d\n", aw, ah, bw, bh);
        status = 1;
    } else {
        long count = 0;
        for (size_t i = 0; i < (size_t)aw * (size_t)ah; i++)
            count += differs(a + 3 * i, b + 3 * i, tolerance);
        printf("%ld\n", count);
    }
    free(a);
    free(b);
    return status;
}

/* The X resources a HiDPI desktop sets (xrdb's RESOURCE_MANAGER on the root): Xft.dpi. */
static int xft_dpi(const char *dpi)
{
    Display *d = open_display();
    char text[64];
    int n = snprintf(text, sizeof text, "Xft.dpi:\t%s\n", dpi);
    XChangeProperty(d, DefaultRootWindow(d), XA_RESOURCE_MANAGER, XA_STRING, 8,
                    PropModeReplace, (unsigned char *)text, n);
    XSync(d, False);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

/* EWMH's "show desktop", as a panel's button asks for it. */
static int show_desktop(int on)
{
    Display *d = open_display();
    XEvent e;
    memset(&e, 0, sizeof e);
    e.xclient.type = ClientMessage;
    e.xclient.window = DefaultRootWindow(d);
    e.xclient.message_type = XInternAtom(d, "_NET_SHOWING_DESKTOP", False);
    e.xclient.format = 32;
    e.xclient.data.l[0] = on;
    XSendEvent(d, DefaultRootWindow(d), False, SubstructureRedirectMask | SubstructureNotifyMask,
               &e);
    XSync(d, False);
    XCloseDisplay(d);
    return errors ? 1 : 0;
}

/* RandR 1.5 monitors, as xrandr --setmonitor makes them: one wide Xvfb screen becomes
   several monitors. The first takes the screen's output, so that the automatic monitor made
   from it goes; the others have none. They last as long as the server (tests run it with
   -noreset). */
static int monitors(int n, char **geometry)
{
    Display *d = open_display();
    if (!d)
        return 1;
    Window root = DefaultRootWindow(d);
    XRRScreenResources *res = XRRGetScreenResources(d, root);
    if (!res || res->noutput < 1) {
        fprintf(stderr, "xtool: the screen has no RandR output\n");
        return 1;
    }
    for (int i = 0; i < n; i++) {
        unsigned w, h;
        int x, y;
        if (sscanf(geometry[i], "%ux%u+%d+%d", &w, &h, &x, &y) != 4) {
            fprintf(stderr, "xtool: %s: expected WxH+X+Y\n", geometry[i]);
            return 1;
        }
        XRRMonitorInfo *m = XRRAllocateMonitor(d, i == 0 ? 1 : 0);
        char name[32];
        snprintf(name, sizeof name, "xtool-%d", i);
        m->name = XInternAtom(d, name, False);
        m->primary = i == 0;
        m->x = x;
        m->y = y;
        m->width = (int)w;
        m->height = (int)h;
        m->mwidth = (int)(w * 254 / 960);   /* 96 dpi */
        m->mheight = (int)(h * 254 / 960);
        if (i == 0)
            m->outputs[0] = res->outputs[0];
        XRRSetMonitor(d, root, m);
        XRRFreeMonitors(m);
    }
    XRRFreeScreenResources(res);
    XSync(d, False);
    int errs = errors;
    XCloseDisplay(d);
    return errs ? 1 : 0;
}

int main(int argc, char **argv)
{
    if (argc < 2)
        return usage();
    const char *cmd = argv[1];
    if (strcmp(cmd, "create") == 0 && (argc == 3 || argc == 4))
        return create(argv[2], argc == 4 ? argv[3] : NULL, 0);
    if (strcmp(cmd, "create-input-only") == 0 && argc == 3)
        return create(argv[2], NULL, 1);
    if (strcmp(cmd, "resize") == 0 && argc == 5)
        return resize_or_destroy(cmd, argv[2], argv[3], argv[4]);
    if ((strcmp(cmd, "destroy") == 0 || strcmp(cmd, "unmap") == 0 || strcmp(cmd, "map") == 0) &&
        argc == 3)
        return resize_or_destroy(cmd, argv[2], NULL, NULL);
    if (strcmp(cmd, "key") == 0 && argc == 4)
        return key(argv[2], argv[3]);
    if (strcmp(cmd, "diff") == 0 && argc == 5)
        return diff(argv[2], argv[3], atoi(argv[4]));
    if (strcmp(cmd, "button") == 0 && argc == 6)
        return button(argv[2], atoi(argv[3]), atoi(argv[4]), atoi(argv[5]));
    if (strcmp(cmd, "drag") == 0 && argc == 7)
        return drag(argv[2], atoi(argv[3]), atoi(argv[4]), atoi(argv[5]), atoi(argv[6]));
    if (strcmp(cmd, "warp") == 0 && argc == 4)
        return warp(atoi(argv[2]), atoi(argv[3]));
    if (strcmp(cmd, "input-shape") == 0 && argc == 3)
        return input_shape(argv[2]);
    if (strcmp(cmd, "snap") == 0 && (argc == 4 || argc == 5))
        return snap(argv[2], argv[3], argc == 5 ? argv[4] : NULL);
    if (strcmp(cmd, "pixels") == 0 && argc >= 5 && argc % 2 == 1)
        return pixels(argv[2], argc - 3, argv + 3);
    if (strcmp(cmd, "lamp") == 0 && argc == 4)
        return lamp(argv[2], argv[3]);
    if (strcmp(cmd, "xft-dpi") == 0 && argc == 3)
        return xft_dpi(argv[2]);
    if (strcmp(cmd, "show-desktop") == 0 && argc == 3)
        return show_desktop(atoi(argv[2]));
    if (strcmp(cmd, "monitors") == 0 && argc >= 3)
        return monitors(argc - 2, argv + 2);
    return usage();
}
