/* The GL 3.3 renderer both video modules share: draws a lava_scene (table, base, cap, wax,
   liquid, glass, diagnostics, overlay text) into the current context's framebuffer. */
#ifndef LAVA_VIDEO_RENDER_H
#define LAVA_VIDEO_RENDER_H

#include <stddef.h>
#include "scene.h"

/* What a pixel of the lamp ends up as, so tests can predict it (all colours 0..1, blending
   premultiplied: dst = src.rgb + dst * (1 - src.a)):

   - Far from the lamp: the background colour exactly (it is the clear colour; the table
     fades into it and reaches it exactly at table_radius; it is not drawn when the eye is
     below it).
   - Base and cap: base_colour / cap_colour lit by a key light from the viewer's upper left,
     a fill from the right, an ambient term and a white-ish specular: roughly
     colour * [0.3, 1.2] plus highlights. The base's top disc also glows with the bulb.
   - Through the bottle, away from wax, near the image column of the axis (where the glass
     is seen face-on and the key highlight, at about -0.45 radius, is not): let C0 be what is
     behind the lamp (background or table), G = glass_colour, g = glass_opacity,
     a = liquid_opacity, L' = liquid_colour * (0.9 + 0.8 * light_power * exp(-2.5 * y / H))
     (y the height of the far liquid surface hit, H the bottle height: the bulb's glow,
     strongest at the bottom). Then
         C1 = G * g + C0 * (1 - g)          far glass wall
         C2 = L' * a + C1 * (1 - a)         liquid (two faces, each 1 - sqrt(1 - a))
         C  = G * g + C2 * (1 - g)          near glass wall
     Towards the outline the glass turns more opaque and bright (Fresnel), which draws the
     bottle's outline, and in the outermost band (one glass thickness wide) the sight line
     misses the liquid, so only glass tints it. The glass and liquid of each side are drawn
     in one pass over the glass surface (scene->liquid gives the bottle height and the
     glass thickness; without it the bottle is bare glass).
   - Wax: opaque, mix(wax, wax_hot, temperature) lit from the bulb below, seen through the
     near liquid face and glass wall (C2/C with the wax in place of C1).
   That is the plain look (scene->look, or no scene->lamp_light). The lit look lights the
   wax with the bulb's light as much of it reaches the wax past the wax (the light grid),
   draws it where the bottle's lens shows it (wider about the axis, never outside the
   glass), scales the table's pool of light with the lamp's output and lights the room
   behind the lamp with it (a glow on the background about the bottle), both in steps of
   1/40 of the output, and shows the liquid's top under the cap; the full look also takes
   the liquid's glow (the term that grows with light_power above) out of the cached lamp
   and adds it each frame past the wax, and lays bloom over the lamp (render_bloom.c).
   scene->effects_off leaves single effects out. See docs/LOOKS.md. */

typedef struct lava_render lava_render;

/* Wax made by a grid whose cells span at most this many pixels (lava_scene.wax_cell_pixels)
   is lit per vertex, which is then indistinguishable from per pixel; half again the
   surface's own 8 leaves room for the frame budget's coarser grids. */
#define LAVA_RENDER_VERTEX_LIT_PIXELS 12.0f

/* Builds shaders and buffers in the current context. Fails (NULL + reason) when the
   context is older than GL 3.3 (the message names the version found) or a shader does not
   compile or link (the message carries the GL log). */
lava_render *lava_render_create(char *err, size_t err_size);

/* Draws the scene into the current framebuffer of width x height pixels. Lamp geometry is
   uploaded only when scene->lamp_serial changes; the wax is streamed every call. The lamp
   without its wax (table, base, cap, glass, liquid) is drawn only when the camera, the lamp,
   its colours or the size change, into a framebuffer of the renderer's own, with each side
   of the bottle alone beside it; each frame copies it where the last frame drew, draws
   the wax, diagnostics and text over it and copies the result (or, see
   lava_render_keep_target, what changed) into the current framebuffer. So a still camera
   pays for the wax alone (at 600x900 on llvmpipe about 2 ms a frame instead of 20), at 24
   bytes a pixel of GPU memory (four RGBA8 images, two depth-stencil buffers). The lit
   looks' table light and room glow are drawn again in the cache when they step, their
   liquid glow over it each frame. The image is the one drawing everything each frame gives.
   Returns 0, or -1 with a reason (bad geometry, a framebuffer that cannot be made, GL
   error). */
int lava_render_draw(lava_render *r, const lava_scene *scene, int width, int height,
                     char *err, size_t err_size);

/* Where in framebuffer 0 a frame goes: its lower-left corner at x, y (GL's window
   coordinates; 0, 0 at first). A lamp drawn on one monitor's part of a window spanning
   several. The rectangles lava_render_changed gives are then in the window's coordinates. */
void lava_render_set_target_origin(lava_render *r, int x, int y);

/* Times the stages (lava_draw_stage) of the next frame drawn: each is finished (glFinish)
   before the next starts and timed by the wall clock, into the sums lava_render_stage_times
   reads. The finishing keeps the GL from overlapping the stages, so that frame costs a little
   more: time one now and then, not every frame. */
void lava_render_time_next_frame(lava_render *r);
/* The timed frames' stages, seconds summed over them, into sums; how many frames were timed. */
int lava_render_stage_times(const lava_render *r, double sums[LAVA_STAGE_COUNT]);

/* Says whether the current framebuffer 0 keeps what is copied into it from one draw to the
   next (OSMesa's buffer; a window whose back buffer is shown by copying, never swapped).
   Then a draw into it copies only the pixels that changed since the last one. Off at
   first; the next draw copies everything. */
void lava_render_keep_target(lava_render *r, int keeps);

/* The rectangles (x, y, w, h in the framebuffer's pixels, rows from the bottom; they may
   overlap) the last lava_render_draw changed in the framebuffer it drew into: the wax as it
   was and is, the overlay text. Returns how many, 0..LAVA_RENDER_RECTS. */
#define LAVA_RENDER_RECTS 4
int lava_render_changed(const lava_render *r, int rects[LAVA_RENDER_RECTS][4]);

/* The last frame drawn, as width x height RGB bytes, top row first, read from the
   renderer's own framebuffer (so it is there after the window's buffers were swapped).
   Returns 0, or -1 when no frame of that size was drawn or GL failed. */
int lava_render_read_rgb(lava_render *r, unsigned char *rgb, int width, int height);

/* "GL_VERSION / GL_RENDERER" of the context it was created in. */
const char *lava_render_gl_info(const lava_render *r);

/* Frees its GL objects (the context must still be current) and itself. */
void lava_render_destroy(lava_render *r);

/* Where overlay text goes in a width x height image: pixels a font pixel, the first line's
   top-left corner, the pitch from line to line, and (a menu) its panel's box. Computed by
   lava_render_text_layout for scene's overlay text, panel and scale. */
typedef struct lava_text_layout {
    int scale, x, y, pitch, lines;
    int panel, panel_x, panel_y, panel_w, panel_h;
} lava_text_layout;

void lava_render_text_layout(const char *text, int panel, int asked_scale, int width,
                             int height, lava_text_layout *out);

/* Which line of text laid out by t is at image point x, y (0 the first; it may be past the
   last), or -1 where none is. */
int lava_render_text_line_at(const lava_text_layout *t, int x, int y);

/* ---- Built-in 5x7 font (render_font.c) --------------------------------------------------- */

#define LAVA_FONT_W 5
#define LAVA_FONT_H 7
#define LAVA_FONT_FIRST 32   /* ' ' */
#define LAVA_FONT_COUNT 96   /* ' ' .. DEL */

/* Rows of character c, top first, bit 4 = leftmost column; lower case maps to upper case and
   characters without a glyph to a box. Writes LAVA_FONT_H bytes into rows. */
void lava_font_glyph(int c, unsigned char rows[LAVA_FONT_H]);

#endif
