/* The video module contract: a platform (SDL2 window or OSMesa headless) plus the GL renderer,
   built as a shared object so libGL and libOSMesa never meet in one process. */
#ifndef LAVA_VIDEO_H
#define LAVA_VIDEO_H

#include <stddef.h>
#include "scene.h"

/* Core and modules are built together; a mismatch means a stale module. */
#define LAVA_VIDEO_ABI 6   /* 6: stage timing; 5: monitors, screen_scale, the overlay's panel and scale, EXPOSED */
#define LAVA_VIDEO_SYMBOL "lava_video_module_entry"

typedef struct lava_video_config {
    int width, height;        /* pixels */
    int fit_screen;           /* no size was asked for: a window too big for the screen it
                                 opens on is made smaller, keeping its shape */
    int scale_to_screen;      /* the size is for an ordinary screen: on a HiDPI one it is
                                 made screen_scale times larger */
    int x, y, has_position;   /* window position from --geometry */
    int fullscreen;
    int resizable;
    int vsync;                /* 1: sync to the display */
    const char *title;

    /* Someone else's window (xscreensaver, --window-id): draw into it, never make one, read
       no input, follow its size, and report its disappearance as LAVA_EVENT_QUIT. */
    unsigned long foreign_window;  /* X window id, or 0 */
    int foreign_root;              /* no id: the (virtual) root window of the screen */

    int borderless;           /* no decorations (widget) */
    int desk_widget;          /* a desktop widget: not in the taskbar or pager, on every
                                 workspace, below other windows unless on_top */
    int on_top;               /* keep above other windows */
    int drag_moves;           /* a left-drag moves the window instead of reporting DRAG */
    int see_through;          /* the desktop shows around the lamp: per-pixel alpha where a
                                 compositor runs, else a window shaped to the lamp */
    int hide_pointer;         /* saver: no pointer over the window */
    int cover_screen;         /* fullscreen: a borderless window the size of the monitor, so
                                 it covers it even with no window manager to ask */
    int monitor;              /* fullscreen and the root window: which monitor to cover or
                                 draw on, 0 the first (as monitor_count counts them); -1 the
                                 whole screen */
    int allow_screensaver;    /* let the system screensaver run (SDL stops it by default) */
    int display_lost_status;  /* exit status, with nothing printed, when the X server goes
                                 away: 0 for a saver or a hack, 1 for a window */
} lava_video_config;

/* Keys: printable keys as their lower-case ASCII code, plus these. */
enum {
    LAVA_KEY_ESCAPE = 27,
    LAVA_KEY_LEFT = 256, LAVA_KEY_RIGHT, LAVA_KEY_UP, LAVA_KEY_DOWN
};

typedef enum lava_event_type {
    LAVA_EVENT_QUIT,        /* window closed */
    LAVA_EVENT_KEY,         /* key pressed: key */
    LAVA_EVENT_KEY_UP,      /* key released: key */
    LAVA_EVENT_DRAG,        /* pointer moved with a button held: button (1 left, 3 right), dx, dy */
    LAVA_EVENT_WHEEL,       /* wheel: dy (positive = away from the user) */
    LAVA_EVENT_RESIZE,      /* new drawable size: width, height */
    LAVA_EVENT_VISIBILITY,  /* visible = 0 when hidden, minimised or fully covered, 1 when seen */
    LAVA_EVENT_BUTTON,      /* button pressed: button (1 left, 2 middle, 3 right), x, y */
    LAVA_EVENT_BUTTON_UP,   /* button released: button, x, y */
    LAVA_EVENT_MOTION,      /* pointer moved with no button held: x, y, dx, dy */
    LAVA_EVENT_MOVED,       /* the window was moved (dragged, or by the window manager): x, y */
    LAVA_EVENT_EXPOSED      /* the window lost what it showed (uncovered): draw it again */
} lava_event_type;

typedef struct lava_event {
    lava_event_type type;
    int key;
    int button;
    float dx, dy;
    int x, y;                 /* pointer position in the window, or the window's position */
    int width, height;
    int visible;
} lava_event;

typedef struct lava_video lava_video;

typedef struct lava_video_module {
    int abi;                  /* LAVA_VIDEO_ABI */
    const char *name;         /* "sdl" or "osmesa" */

    /* Creates the surface and a GL context with the renderer ready. NULL + reason on failure
       (e.g. no display, or a GL version found that is older than the 3.3 needed). */
    lava_video *(*open)(const lava_video_config *config, char *err, size_t err_size);

    /* Takes the next pending event; returns 1 if one was written, 0 if none is left. */
    int (*poll_event)(lava_video *video, lava_event *event);

    /* Current drawable size in pixels. */
    void (*get_size)(lava_video *video, int *width, int *height);

    /* Renders the scene into the back buffer. Returns 0, or -1 with a reason. */
    int (*draw)(lava_video *video, const lava_scene *scene, char *err, size_t err_size);

    /* Shows the back buffer (swaps in a window; nothing headless, where read_rgb waits for
       the drawing). */
    void (*present)(lava_video *video);

    /* Copies the last drawn image as packed RGB, top row first. Returns 0 or -1. */
    int (*read_rgb)(lava_video *video, unsigned char *rgb, int width, int height);

    /* Toggles fullscreen (no-op headless). */
    void (*set_fullscreen)(lava_video *video, int on);

    /* "GL_VERSION / GL_RENDERER" of the context, for --diagnostics and error messages. */
    const char *(*gl_info)(lava_video *video);

    void (*close)(lava_video *video);

    /* Optional (NULL where there is no window): the window's position on the screen. */
    void (*get_position)(lava_video *video, int *x, int *y);

    /* Optional: keeps the window above others, or not. */
    void (*set_on_top)(lava_video *video, int on);

    /* Optional: which line of overlay text (with the scene's overlay_panel and
       overlay_scale) is drawn at window point x, y in the window as it is now (0 the first;
       it may be past the text's last line), or -1 where no line is. For menus drawn as
       overlay text. */
    int (*text_line_at)(lava_video *video, const char *text, int panel, int scale, int x,
                        int y);

    /* Optional: how many monitors the screen has (XRandR's, else the platform's displays);
       1 where it cannot tell. */
    int (*monitor_count)(lava_video *video);

    /* Optional: the desktop's scale for its screen, 1 on an ordinary one, 2 on a HiDPI one
       ($GDK_SCALE, else X's Xft.dpi over 96): how much larger to make what a user reads. */
    int (*screen_scale)(lava_video *video);

    /* Optional: makes the window this size (the widget's menu sizes). */
    void (*set_size)(lava_video *video, int width, int height);

    /* Optional: times the stages of the next frame drawn (lava_render_time_next_frame). */
    void (*time_next_frame)(lava_video *video);
    /* Optional: the timed frames' stages (lava_draw_stage), seconds summed over them, into
       sums; how many frames were timed. */
    int (*stage_times)(lava_video *video, double sums[LAVA_STAGE_COUNT]);
} lava_video_module;

#endif
