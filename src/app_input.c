/* The program's input: keys, the pointer, the saver's quit-on-input, window events and the
   widget's menu. */
#include "app_private.h"

#define MENU_ENTRIES 8
/* The widget menu's entries, one a line, as the keys that choose them. */
static const int menu_keys[MENU_ENTRIES] = { 't', 'b', 'o', '1', '2', '3', 'q',
                                             LAVA_KEY_ESCAPE };

/* The widget's sizes in its menu, for an ordinary screen (times the screen's scale). */
static const int menu_sizes[3][2] = { {140, 280}, {LAVA_WIDGET_WIDTH, LAVA_WIDGET_HEIGHT},
                                      {300, 600} };
static const char *const menu_size_names[3] = { "Small", "Medium", "Large" };

/* A key's change, said on screen for a moment: the surface keys change nothing else in
   sight at once, and a user must see that the key did something. */
#define NOTICE_SECONDS 2.5

static void set_host_param(lava_app *a, int index, double value)
{
    const lava_param_desc *p = &lava_host_params[index];
    double v = fmin(p->max, fmax(p->min, value));
    a->s.values.host[index] = v;
    if (index == LAVA_HOST_GRID_CELL)
        snprintf(a->notice, sizeof a->notice, "cell %.3g cm%s (S/X)", v,
                 v >= p->max ? ", most" : "");
    else
        snprintf(a->notice, sizeof a->notice, "level %.2f%s (A/Z)", v,
                 v >= p->max ? ", most" : v <= p->min ? ", least" : "");
    a->notice_until = lava_app_now_seconds() + NOTICE_SECONDS;
}

/* Widget: remember that the settings changed; they are written a moment later. */
void lava_app_widget_changed(lava_app *a)
{
    if (a->opt->mode != LAVA_MODE_WIDGET)
        return;
    a->ws_dirty = 1;
    a->ws_changed_at = lava_app_now_seconds();
}

static void handle_key(lava_app *a, int key, int down)
{
    int arrow = key == LAVA_KEY_LEFT ? 0 : key == LAVA_KEY_RIGHT ? 1 : key == LAVA_KEY_UP ? 2
              : key == LAVA_KEY_DOWN ? 3 : -1;
    if (arrow >= 0) {
        a->held[arrow] = down;
        return;
    }
    if (!down)
        return;
    switch (key) {
    case 'q': case LAVA_KEY_ESCAPE: a->quit = 1; break;
    case 'p': a->paused = !a->paused; break;
    case 'r': a->diagnostics = !a->diagnostics; break;
    case 'g': a->show_grid = !a->show_grid; break;
    case 'f':
        a->fullscreen = !a->fullscreen;
        a->vm->set_fullscreen(a->video, a->fullscreen);
        break;
    case 't': lava_app_next_theme(a); break;
    case 'b': lava_app_next_backend(a); break;
    case 'm':
        if (a->opt->mode == LAVA_MODE_WIDGET)
            lava_app_widget_menu(a);
        break;
    case 'o':
        if (a->opt->mode == LAVA_MODE_WIDGET)
            lava_app_toggle_on_top(a);
        break;
    case 'a': set_host_param(a, LAVA_HOST_ISO_THRESHOLD,
                             a->s.values.host[LAVA_HOST_ISO_THRESHOLD] + 0.05); break;
    case 'z': set_host_param(a, LAVA_HOST_ISO_THRESHOLD,
                             a->s.values.host[LAVA_HOST_ISO_THRESHOLD] - 0.05); break;
    case 's': set_host_param(a, LAVA_HOST_GRID_CELL, a->s.surface_cell * 1.25); break;
    case 'x': set_host_param(a, LAVA_HOST_GRID_CELL, a->s.surface_cell / 1.25); break;
    default: break;
    }
}

/* --saver: a key, a button or the pointer moving more than a few pixels from where it was
   first seen ends the run (key releases do not: the key that started us may come up). */
static void saver_event(lava_app *a, const lava_event *ev)
{
    switch (ev->type) {
    case LAVA_EVENT_QUIT: case LAVA_EVENT_KEY: case LAVA_EVENT_BUTTON:
        a->quit = 1;
        break;
    case LAVA_EVENT_MOTION: case LAVA_EVENT_DRAG:
        /* Going fullscreen makes motion of its own (SDL may report the pointer at the
           window's centre): only motion once the lamp has been up a moment counts. */
        if (a->saver_armed_at == 0.0 || lava_app_now_seconds() < a->saver_armed_at)
            break;
        if (!a->have_pointer) {
            a->have_pointer = 1;
            a->pointer_x0 = ev->x;
            a->pointer_y0 = ev->y;
        } else if (abs(ev->x - a->pointer_x0) > SAVER_MOTION_PIXELS ||
                   abs(ev->y - a->pointer_y0) > SAVER_MOTION_PIXELS) {
            a->quit = 1;
        }
        break;
    case LAVA_EVENT_RESIZE:
        a->width = ev->width;
        a->height = ev->height;
        lava_camera_set_viewport(&a->camera, ev->width, ev->height);
        break;
    case LAVA_EVENT_VISIBILITY: a->visible = ev->visible; break;
    default: break;
    }
}

void lava_app_handle_events(lava_app *a)
{
    const lava_options *o = a->opt;
    int widget = o->mode == LAVA_MODE_WIDGET;
    lava_app_reload_theme_if_changed(a);   /* a saved theme file is an event too */
    lava_event ev;
    while (a->vm->poll_event(a->video, &ev)) {
        /* Anything but the bare pointer may change what a paused lamp shows. */
        if (ev.type != LAVA_EVENT_MOTION)
            a->redraw = 1;
        if (o->saver && o->mode != LAVA_MODE_FOREIGN) {
            saver_event(a, &ev);
            continue;
        }
        switch (ev.type) {
        case LAVA_EVENT_QUIT: a->quit = 1; break;
        case LAVA_EVENT_KEY:
            if (a->menu_open)
                lava_app_menu_key(a, ev.key);
            else
                handle_key(a, ev.key, 1);
            break;
        case LAVA_EVENT_KEY_UP: handle_key(a, ev.key, 0); break;
        case LAVA_EVENT_BUTTON:
            if (ev.button == 3) {
                a->right_down = 1;
                a->right_travel = 0.0f;
            }
            break;
        case LAVA_EVENT_BUTTON_UP:
            if (a->menu_open) {
                /* A click on an entry chooses it; any other click closes the menu. */
                int line = ev.button == 1 && a->vm->text_line_at
                               ? a->vm->text_line_at(a->video, a->menu, 1,
                                                     MENU_TEXT_SCALE * a->screen_scale, ev.x,
                                                     ev.y)
                               : -1;
                lava_app_menu_key(a, line >= 0 && line < MENU_ENTRIES ? menu_keys[line]
                                                                      : LAVA_KEY_ESCAPE);
            } else if (ev.button == 3 && a->right_down && a->right_travel < CLICK_SLOP_PIXELS &&
                       widget) {
                lava_app_widget_menu(a);
            }
            if (ev.button == 3)
                a->right_down = 0;
            break;
        case LAVA_EVENT_DRAG:
            if (ev.button == 1) {
                lava_camera_orbit(&a->camera, ev.dx * DRAG_RADIANS_PER_PIXEL,
                                  ev.dy * DRAG_RADIANS_PER_PIXEL);
            } else if (ev.button == 3) {
                a->right_travel += fabsf(ev.dx) + fabsf(ev.dy);
                /* In the widget a short right press opens the menu: zoom only past it. */
                if (!widget || a->right_travel >= CLICK_SLOP_PIXELS)
                    lava_camera_zoom(&a->camera, expf(ev.dy * ZOOM_PER_PIXEL));
            }
            break;
        case LAVA_EVENT_WHEEL:
            lava_camera_zoom(&a->camera, ev.dy > 0 ? ZOOM_PER_WHEEL_STEP
                                                   : 1.0f / ZOOM_PER_WHEEL_STEP);
            break;
        case LAVA_EVENT_RESIZE:
            a->width = ev.width;
            a->height = ev.height;
            lava_camera_set_viewport(&a->camera, ev.width, ev.height);
            if (widget && (a->ws.width != ev.width || a->ws.height != ev.height)) {
                a->ws.width = ev.width;
                a->ws.height = ev.height;
                lava_app_widget_changed(a);
            }
            break;
        case LAVA_EVENT_MOVED:
            if (widget && (!a->ws.has_position || a->ws.x != ev.x || a->ws.y != ev.y)) {
                a->ws.x = ev.x;
                a->ws.y = ev.y;
                a->ws.has_position = 1;
                lava_app_widget_changed(a);
            }
            break;
        case LAVA_EVENT_VISIBILITY: a->visible = ev.visible; break;
        case LAVA_EVENT_MOTION: break;
        case LAVA_EVENT_EXPOSED: break;   /* drawn again: redraw is set */
        }
    }
}

/* The widget's menu (a right click, or M): drawn as overlay text in the window's corner, one
   entry a line; a click on an entry or its key chooses it, anything else closes it. Drawn by
   the lamp's own renderer, so it needs no toolkit and no X fonts, and the lamp goes on
   moving behind it. */
static void menu_text(lava_app *a)
{
    int k = a->screen_scale;
    size_t n = (size_t)snprintf(a->menu, sizeof a->menu, "%-13s T\n%-13s B\n[%c] %-9s O\n",
                                "Next theme", "Next backend", a->on_top ? 'x' : ' ', "On top");
    for (int i = 0; i < 3 && n < sizeof a->menu; i++) {
        int on = a->ws.width == menu_sizes[i][0] * k && a->ws.height == menu_sizes[i][1] * k;
        n += (size_t)snprintf(a->menu + n, sizeof a->menu - n, "(%c) %-9s %d\n",
                              on ? '*' : ' ', menu_size_names[i], i + 1);
    }
    if (n < sizeof a->menu)
        snprintf(a->menu + n, sizeof a->menu - n, "%-13s Q\n%-11s Esc", "Quit", "Close");
}

/* The menu's size entry i: the window made that size, kept in widget.cfg by its RESIZE. */
static void menu_size(lava_app *a, int i)
{
    if (a->vm->set_size)
        a->vm->set_size(a->video, menu_sizes[i][0] * a->screen_scale,
                        menu_sizes[i][1] * a->screen_scale);
}

void lava_app_widget_menu(lava_app *a)
{
    a->menu_open = 1;
    a->right_down = 0;
    menu_text(a);
}

void lava_app_toggle_on_top(lava_app *a)
{
    a->on_top = !a->on_top;
    if (a->vm->set_on_top)
        a->vm->set_on_top(a->video, a->on_top);
    a->ws.on_top = a->on_top;
    lava_app_widget_changed(a);
}

/* A key while the menu is open: its entry's action (T, B, O, Q), then the menu closes; Esc
   (or any other key) only closes it. */
void lava_app_menu_key(lava_app *a, int key)
{
    a->menu_open = 0;
    switch (key) {
    case 't': lava_app_next_theme(a); break;
    case 'b': lava_app_next_backend(a); break;
    case 'o': lava_app_toggle_on_top(a); break;
    case '1': case '2': case '3': menu_size(a, key - '1'); break;
    case 'q': a->quit = 1; break;
    default: break;
    }
}
