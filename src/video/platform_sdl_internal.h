/* What the SDL video module's files share (private to src/video/platform_sdl*.c): the window's
   state and the steps one file hands another. */
#ifndef LAVA_VIDEO_PLATFORM_SDL_INTERNAL_H
#define LAVA_VIDEO_PLATFORM_SDL_INTERNAL_H

#include "video.h"
#include "render.h"
#include "gl.h"

#include <SDL.h>
#include <SDL_syswm.h>
#include <GL/glx.h>
#include <X11/Xlib.h>
#include <X11/Xatom.h>
#include <X11/Xproto.h>
#include <X11/Xutil.h>
#include <X11/extensions/shape.h>
#include <X11/extensions/Xrandr.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define DRAG_SLOP 3               /* pixels a press may move and still count as a click */
#define SHAPE_ALPHA_MIN 8         /* 0..255: pixels with less coverage are cut out */
/* Windows of at most this many pixels (400x600) are rasterized on the drawing thread alone
   when Mesa draws on the CPU (lava_sdl_fit_software_rasterizer). */
#define SMALL_WINDOW_PIXELS (400L * 600L)
#define LAVA_SDL_MAX_MONITORS 16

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
       then never swapped and keeps the last frame (lava_sdl_present_by_copy). NULL:
       swapped. */
    void (*copy_sub)(Display *, GLXDrawable, int, int, int, int);
    int exposed;              /* the window lost what it showed: the next present copies all */
    int expose_untold;        /* ... and the core has not yet heard (LAVA_EVENT_EXPOSED) */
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
    /* The root window on one monitor of several: the lamp is drawn in `region` (root
       coordinates) only, and shown by copying that part alone, so that the other monitors'
       lamps (other processes) keep theirs. fw, fh are the region's size; root_w, root_h
       the root's. */
    int has_region;
    SDL_Rect region;
    int root_w, root_h;
    int monitors;             /* the screen's, as lava_sdl_monitors counted them */
    int round_checked;        /* polled once during this round of poll_event calls */
    int pending_resize;
    int gone;                 /* 1: the window went away; 2: and QUIT has been reported */

    /* Widget: dragging the window, see-through background. */
    int drag_moves;
    int dragging, drag_moved, drag_gx, drag_gy, drag_wx, drag_wy;
    int pending_moved;
    int argb;                 /* per-pixel alpha: drawn with a transparent clear */
    int shaped;               /* no compositor: the window is cut to the lamp's outline */
    int input_shaped;         /* ARGB: clicks where nothing is drawn go to the desktop */
    int covers_screen;        /* made borderless at the monitor's size (fullscreen) */
    SDL_Rect cover;           /* fullscreen: the monitor covered, in root coordinates */
    int wm_fullscreen;        /* fullscreen asked of the window manager (EWMH), not of SDL:
                                 the monitor is not one of SDL's displays */
    int windowed_w, windowed_h;  /* its size once it leaves fullscreen */
    int compositor_gone;      /* ARGB, but the compositor stopped: drawn opaque and cut */
    Uint32 compositor_checked;  /* SDL ticks of the last look for the compositor */
    int desk_widget;          /* a desk widget: its layer follows on_top (EWMH BELOW/ABOVE) */
    int shape_w, shape_h;
    unsigned shape_serial;
    float shape_view[16], shape_proj[16];
    int shape_valid, shape_overlay;
    unsigned char *shape_pixels;
    size_t shape_capacity;
    XRectangle *rects;
    size_t rect_capacity;
};

/* ---- Across the files ----------------------------------------------------------------------- */

/* The GL attributes every window asks for: double-buffered, 24-bit depth, 8-bit colour and
   alpha when asked (platform_sdl.c). */
void lava_sdl_base_attributes(int alpha);

/* Lets Mesa's software rasterizer draw a small window on the drawing thread alone
   (platform_sdl.c). */
void lava_sdl_fit_software_rasterizer(int width, int height);

/* Opens someone else's X window (or the root) with a GL context; -1 with a reason
   (platform_sdl_x11.c). */
int lava_sdl_create_foreign(lava_video *v, const lava_video_config *config, char *err,
                            size_t err_size);

/* Sets the status to end with when the X server goes away and, on X11, the handler that
   ends so (platform_sdl_x11.c). */
void lava_sdl_x11_on_lost(int status, int x11);

/* The widget's see-through background: an ARGB visual under a compositor, else a shaped
   window (platform_sdl_x11.c). */
void lava_sdl_choose_see_through(lava_video *v);

/* An ARGB widget follows its compositor, once a second: while none runs the window is drawn
   opaque and cut to the lamp (transparent pixels would show black), and back when one
   returns. */
void lava_sdl_follow_compositor(lava_video *v);

/* The screen's monitors in root coordinates, the primary first, then left to right: RandR
   1.5's (the outputs a desktop shows, and those made with xrandr --setmonitor), else SDL's
   displays. At most max; returns how many (platform_sdl_x11.c). */
int lava_sdl_monitors(Display *d, SDL_Rect *out, int max);

/* Asks the window manager to make the window fullscreen, or not (EWMH; platform_sdl_x11.c). */
void lava_sdl_ask_fullscreen(lava_video *v, int on);

/* Makes the Motif hints' atom so that a borderless window stays undecorated
   (platform_sdl_x11.c). */
void lava_sdl_motif_hints_atom(Display *d);

/* The X window of an SDL window, or None (platform_sdl_x11.c). */
Window lava_sdl_x11_window_of(SDL_Window *w);

/* A desk widget's EWMH hints, set on its window while it is not mapped: on every workspace
   (_NET_WM_DESKTOP all, STICKY), out of the taskbar and pager, and a desktop window BELOW
   other windows unless on top (a dock, ABOVE); "show desktop" leaves both in place. */
void lava_sdl_desk_widget_hints(lava_video *v, int on_top);


/* Shows frames by copying what changed where the rasterizer is Mesa's software one
   (platform_sdl_x11.c). */
void lava_sdl_present_by_copy(lava_video *v);

/* The root drawn on one monitor: shown by copying its part alone on any GL with
   GLX_MESA_copy_sub_buffer; without it, the whole root again, one lamp (platform_sdl_x11.c). */
void lava_sdl_region_start(lava_video *v);

/* Swaps, not copies, the next frames when the size changed or a copy failed
   (platform_sdl_x11.c). */
void lava_sdl_copy_check(lava_video *v, int w, int h);

/* Gives back the X error handler present-by-copy replaced (platform_sdl_x11.c). */
void lava_sdl_copy_end(lava_video *v);

/* Takes the visibility and expose events waiting on our X connection (platform_sdl_x11.c). */
void lava_sdl_read_visibility(lava_video *v);

/* Cuts the widget's window to the lamp's outline when it can have changed
   (platform_sdl_x11.c). */
void lava_sdl_update_shape(lava_video *v, const lava_scene *scene, int w, int h);

/* The next event for the core; 0 when there is none (platform_sdl_events.c). */
int lava_sdl_poll_event(lava_video *v, lava_event *e);

#endif
