/* The SDL video module's events: SDL's keys, buttons, motion, wheel and window events as
   lava_events, the widget's dragging, and the foreign window's size and state, polled. */
#include "platform_sdl_internal.h"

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

/* Writes a VISIBILITY event and returns 1 if the window became seen or unseen since the core
   was last told; else an EXPOSED one if it lost its pixels since then. */
static int visibility_event(lava_video *v, lava_event *e)
{
    if (v->expose_untold) {
        v->expose_untold = 0;
        e->type = LAVA_EVENT_EXPOSED;
        return 1;
    }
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
            if (v->has_region) {
                /* The part stays (a lamp a monitor); a new root height moves it in GL's
                   bottom-up coordinates. */
                if (wa.width != v->root_w || wa.height != v->root_h) {
                    v->root_w = wa.width;
                    v->root_h = wa.height;
                    lava_render_set_target_origin(v->render, v->region.x,
                                                  v->root_h - v->region.y - v->region.h);
                    v->exposed = 1;
                }
            } else if (wa.width != v->fw || wa.height != v->fh) {
                v->fw = wa.width;
                v->fh = wa.height;
                v->pending_resize = 1;
            }
            v->shown = wa.map_state == IsViewable;
            lava_sdl_read_visibility(v);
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

/* SDL's window events: size, position (the widget's drag reports its own) and the window
   shown or hidden; 1 when e holds one for the core. */
static int window_event(lava_video *v, const SDL_Event *ev, lava_event *e)
{
    switch (ev->window.event) {
    case SDL_WINDOWEVENT_EXPOSED:
        v->exposed = 1;
        e->type = LAVA_EVENT_EXPOSED;
        return 1;
    case SDL_WINDOWEVENT_SIZE_CHANGED:
        e->type = LAVA_EVENT_RESIZE;
        SDL_GL_GetDrawableSize(v->window, &e->width, &e->height);
        v->shape_valid = 0;
        return 1;
    case SDL_WINDOWEVENT_MOVED:
        if (v->dragging)
            return 0; /* reported once, when the drag ends */
        e->type = LAVA_EVENT_MOVED;
        e->x = ev->window.data1;
        e->y = ev->window.data2;
        return 1;
    case SDL_WINDOWEVENT_HIDDEN:
    case SDL_WINDOWEVENT_MINIMIZED:
        v->shown = 0;
        return visibility_event(v, e);
    case SDL_WINDOWEVENT_SHOWN:
    case SDL_WINDOWEVENT_RESTORED:
    case SDL_WINDOWEVENT_MAXIMIZED:
        v->shown = 1;
        return visibility_event(v, e);
    default:
        return 0;
    }
}

int lava_sdl_poll_event(lava_video *v, lava_event *e)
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
            if (window_event(v, &ev, e))
                return 1;
            break;
        default:
            break;
        }
    }
    memset(e, 0, sizeof *e);
    lava_sdl_read_visibility(v);
    return visibility_event(v, e);
}
