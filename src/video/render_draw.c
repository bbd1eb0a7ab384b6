/* The renderer's frame: the lamp drawn into the view cache when the view changed, then the
   wax, diagnostics and text over a copy of it, and what changed copied out. */
#include "render_internal.h"
#include "lamp_light.h"
#include "lavalamp/error.h"

#include <math.h>
#include <string.h>
#include <time.h>

/* A direction given in view space (x right, y up, z towards the viewer) in world space. */
static void view_dir_to_world(const float view[16], float x, float y, float z, float out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = view[i * 4] * x + view[i * 4 + 1] * y + view[i * 4 + 2] * z;
    float l = sqrtf(out[0] * out[0] + out[1] * out[1] + out[2] * out[2]);
    if (l > 1e-6f)
        for (int i = 0; i < 3; i++)
            out[i] /= l;
}

static double wall_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + (double)t.tv_nsec * 1e-9;
}

/* The end of a stage of a timed frame: its work finished, its time added. */
static void stage_end(lava_render *r, lava_draw_stage stage)
{
    if (!r->timing)
        return;
    glFinish();
    double t = wall_seconds();
    r->stage_sum[stage] += t - r->stage_mark;
    r->stage_mark = t;
}

void lava_render_time_next_frame(lava_render *r)
{
    if (r)
        r->time_next = 1;
}

int lava_render_stage_times(const lava_render *r, double sums[LAVA_STAGE_COUNT])
{
    for (int i = 0; i < LAVA_STAGE_COUNT; i++)
        sums[i] = r ? r->stage_sum[i] : 0.0;
    return r ? r->stage_frames : 0;
}

static void frame_lights_of(const lava_scene *s, frame_lights *fl)
{
    memset(fl, 0, sizeof *fl);
    view_dir_to_world(s->view, -0.8f, 0.25f, 0.55f, fl->key);
    view_dir_to_world(s->view, 0.7f, 0.1f, 0.7f, fl->fill);
    fl->power = clamp01(s->light_power);
    fl->light = (lava_rgb){ s->light.r * fl->power, s->light.g * fl->power,
                            s->light.b * fl->power };
    for (int i = 0; i < 3; i++) {
        fl->light_lo[i] = s->lamp_light ? s->lamp_light->lo[i] : 0.0f;
        float span = s->lamp_light ? s->lamp_light->hi[i] - s->lamp_light->lo[i] : 1.0f;
        fl->light_span[i] = span > 1e-6f ? span : 1.0f;
    }
}

/* One side of the bottle: its far wall (glass, then the liquid in front of it) or its near
   wall (liquid, then glass), in one pass. Depth-tested against the opaque parts but not
   written; pushed back a little so that ends coplanar with the base or cap lose to them
   without flicker. Marks its pixels in the stencil (LAVA_RENDER_STENCIL_GLASS). */
static void draw_bottle_side(const lava_render *r, const lava_scene *s, const frame_lights *fl,
                             int mode)
{
    glEnable(GL_CULL_FACE);
    glCullFace(mode == MODE_BOTTLE_FAR ? GL_FRONT : GL_BACK);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_ALWAYS, LAVA_RENDER_STENCIL_GLASS, LAVA_RENDER_STENCIL_GLASS);
    glStencilMask(LAVA_RENDER_STENCIL_GLASS);
    glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    glDepthMask(GL_FALSE);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 4.0f);
    float lo = clamp01(s->liquid_opacity);
    float liquid_face = 1.0f - sqrtf(1.0f - lo);  /* two faces compose to liquid_opacity */
    const lit_program *p = lava_render_use_lit(r, mode, s, fl, NULL);
    uniform_rgb(p->colour, s->glass_colour);
    uniform_rgb(p->colour2, s->liquid_colour);
    glUniform1f(p->alpha, clamp01(s->glass_opacity));
    glUniform1f(p->liquid_alpha, s->liquid ? liquid_face : 0.0f);
    glUniform1f(p->thickness, r->glass_thickness);
    lava_render_mesh_draw(&r->glass);
    glStencilMask(0xff);
    glDisable(GL_STENCIL_TEST);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glCullFace(GL_BACK);
    glDisable(GL_CULL_FACE);
}

float lava_render_table_model(const lava_render *r, const lava_scene *s, float model[16])
{
    float tr = s->table_radius > 0.0f ? s->table_radius : 4.0f * r->lamp_radius;
    const float m[16] = { tr, 0, 0, 0, 0, 1, 0, 0, 0, 0, tr, 0, 0, s->table_y, 0, 1 };
    memcpy(model, m, sizeof m);
    return tr;
}

/* Seen from below the table would hide the lamp (and fight with the base's bottom): then
   there is none, as if the lamp stood on glass. */
int lava_render_table_shown(const lava_scene *s)
{
    return s->eye[1] > s->table_y && !s->transparent;
}

float lava_render_table_atten(const lava_render *r)
{
    return 2.0f * r->lamp_radius;
}

/* The lamp without wax into the view cache: opaque parts front to back (base and cap before
   the table they stand on, so the table's hidden pixels fail the depth test before they are
   shaded), the sides of the bottle alone over nothing (marking the glass's pixels in the
   stencil: draw_wax lays the near side over the wax), the table, the room's glow on the
   background, then the bottle over them. The lit look draws the table and the glow again
   when their light steps (lava_render_relight_room): the bare table's pixels are marked as
   it is drawn, and the little of the table seen through the glass keeps the plain look's
   fixed light. */
static void draw_lamp(lava_render *r, const lava_scene *s, const frame_lights *fl, int width,
                      int height)
{
    view_cache *c = &r->cache;
    glBindFramebuffer(GL_FRAMEBUFFER, c->lamp.fbo);
    if (s->transparent)
        glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
    else
        glClearColor(clamp01(s->background.r), clamp01(s->background.g),
                     clamp01(s->background.b), 1.0f);
    glClearDepth(1.0);
    glClearStencil(0);
    glDepthMask(GL_TRUE);
    glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT);

    glEnable(GL_CULL_FACE);
    const lit_program *p = lava_render_use_lit(r, MODE_METAL, s, fl, NULL);
    uniform_rgb(p->colour, s->base_colour);
    lava_render_mesh_draw(&r->base);
    uniform_rgb(p->colour, s->cap_colour);
    lava_render_mesh_draw(&r->cap);
    /* The coil stands in the liquid: seen through the lens, as the wax is. */
    p = lava_render_use_lit(r, MODE_COIL, s, fl, NULL);
    uniform_rgb(p->colour, s->coil_colour);
    lava_render_mesh_draw(&r->coil);
    glDisable(GL_CULL_FACE);

    const GLuint side_fbo[2] = { c->far_fbo, c->glass_fbo };
    for (int i = 0; i < 2; i++) {
        glBindFramebuffer(GL_FRAMEBUFFER, side_fbo[i]);
        glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
        glClear(GL_COLOR_BUFFER_BIT);
        draw_bottle_side(r, s, fl, i == 0 ? MODE_BOTTLE_FAR : MODE_BOTTLE_NEAR);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, c->lamp.fbo);

    /* Table: a dark surface under the lamp with a pool of its light, fading out. */
    r->table_pool = lava_render_table_pool(s, fl);
    if (lava_render_table_shown(s)) {
        glEnable(GL_STENCIL_TEST);
        glStencilFunc(GL_EQUAL, LAVA_RENDER_STENCIL_TABLE, LAVA_RENDER_STENCIL_GLASS);
        glStencilMask(LAVA_RENDER_STENCIL_TABLE);
        glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
        lava_render_table(r, s, fl, r->table_pool);
        glStencilFunc(GL_EQUAL, LAVA_RENDER_STENCIL_GLASS, LAVA_RENDER_STENCIL_GLASS);
        glStencilMask(0);
        lava_render_table(r, s, fl, lava_render_table_pool_fixed(s, fl));
        glStencilMask(0xff);
        glDisable(GL_STENCIL_TEST);
    }
    r->room_glow = fl->glow;
    lava_render_draw_room_glow(r, s, fl);
    const int all[4] = { 0, 0, width, height };
    lava_render_compose_glass(r, all);
}

void lava_render_layer(const lava_render *r, GLuint tex)
{
    glUseProgram(r->layer);
    glUniform1i(r->layer_tex, 0);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, tex);
    glBindVertexArray(r->layer_vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindTexture(GL_TEXTURE_2D, 0);
}

/* Laying a side's cached texels (premultiplied colour and coverage, 8-bit, drawn over
   nothing against the lamp's depth) with the blend function it was drawn with gives the
   very bytes drawing it there gives; and the glass is composed this one way whether the lamp
   was just drawn or what is behind the glass was drawn again. */
void lava_render_compose_glass(const lava_render *r, const int rect[4])
{
    glEnable(GL_SCISSOR_TEST);
    glScissor(rect[0], rect[1], rect[2], rect[3]);
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    lava_render_layer(r, r->cache.far_glass);
    lava_render_layer(r, r->cache.glass);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_SCISSOR_TEST);
}

int lava_render_project(const lava_render *r, const lava_scene *s, const float p[3], int width,
                        int height, float xy[2])
{
    float e[4], clip[4];
    for (int i = 0; i < 4; i++)
        e[i] = s->view[i] * p[0] + s->view[4 + i] * p[1] + s->view[8 + i] * p[2] + s->view[12 + i];
    for (int i = 0; i < 4; i++)
        clip[i] = r->projection[i] * e[0] + r->projection[4 + i] * e[1] +
                  r->projection[8 + i] * e[2] + r->projection[12 + i] * e[3];
    if (!(clip[3] > 1e-6f) || !isfinite(clip[0]) || !isfinite(clip[1]))
        return 0;
    xy[0] = (clip[0] / clip[3] + 1.0f) * 0.5f * (float)width;
    xy[1] = (clip[1] / clip[3] + 1.0f) * 0.5f * (float)height;
    return 1;
}

int lava_render_box_rect(const lava_render *r, const lava_scene *s, const float lo[3],
                         const float hi[3], int width, int height, int rect[4])
{
    float x0 = (float)width, y0 = (float)height, x1 = 0.0f, y1 = 0.0f;
    for (int c = 0; c < 8; c++) {
        float p[3] = { (c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1],
                       (c & 4) ? hi[2] : lo[2] };
        float xy[2];
        if (!lava_render_project(r, s, p, width, height, xy)) {
            x0 = y0 = 0.0f;
            x1 = (float)width;
            y1 = (float)height;
            break;
        }
        x0 = xy[0] < x0 ? xy[0] : x0;
        x1 = xy[0] > x1 ? xy[0] : x1;
        y0 = xy[1] < y0 ? xy[1] : y0;
        y1 = xy[1] > y1 ? xy[1] : y1;
    }
    /* One pixel of margin for rounding, clamped to the image. */
    float px0 = floorf(x0) - 1.0f, px1 = ceilf(x1) + 1.0f;
    float py0 = floorf(y0) - 1.0f, py1 = ceilf(y1) + 1.0f;
    px0 = px0 < 0.0f ? 0.0f : px0;
    py0 = py0 < 0.0f ? 0.0f : py0;
    px1 = px1 > (float)width ? (float)width : px1;
    py1 = py1 > (float)height ? (float)height : py1;
    if (!(px1 > px0) || !(py1 > py0))
        return 0;
    rect[0] = (int)px0;
    rect[1] = (int)py0;
    rect[2] = (int)(px1 - px0);
    rect[3] = (int)(py1 - py0);
    return 1;
}

/* The pixels the wax can cover: its bounding box, across the whole glass in the lit looks
   (the lens shows the wax wider about the axis, never outside the glass; near the back of
   the bottle more than three times as far from it as it is). */
static int wax_rect(const lava_render *r, const lava_scene *s, int width, int height,
                    int rect[4])
{
    const lava_geometry *g = s->wax_mesh;
    float lo[3], hi[3];
    memcpy(lo, g->vertices[0].position, sizeof lo);
    memcpy(hi, lo, sizeof hi);
    for (uint32_t i = 1; i < g->vertex_count; i++)
        for (int k = 0; k < 3; k++) {
            float v = g->vertices[i].position[k];
            lo[k] = v < lo[k] ? v : lo[k];
            hi[k] = v > hi[k] ? v : hi[k];
        }
    if (lava_render_effect(s, LAVA_EFFECT_LENS) && s->liquid_index > 1.0f) {
        float rad = r->glass_radius;
        for (int k = 0; k < 3; k += 2) {
            lo[k] = lo[k] < -rad ? lo[k] : -rad;
            hi[k] = hi[k] > rad ? hi[k] : rad;
        }
    }
    return lava_render_box_rect(r, s, lo, hi, width, height, rect);
}

/* The wax over the copied lamp, marking its pixels in the stencil; then the bottle's near
   side over those pixels only. Wax is opaque and lies inside the bottle, so a wax pixel is
   the wax seen through the near side, and every other pixel is the lamp as cached: the
   same image as drawing the whole lamp around the wax. The near side is not drawn again:
   the view cache holds it alone, blended over nothing (premultiplied colour and coverage
   as 8-bit texels), and blending that texel over the wax with the same blend function
   gives the very bytes the glass pass gave (it was 2 ms a frame at 600x900 on llvmpipe:
   the glass's thousands of triangles were set up and shaded again). Both passes are cut
   to the wax's rectangle. */
static void draw_wax(lava_render *r, const lava_scene *s, const frame_lights *fl,
                     const int rect[4])
{
    lava_render_upload_stream(&r->wax, s->wax_mesh);
    glEnable(GL_SCISSOR_TEST);
    glScissor(rect[0], rect[1], rect[2], rect[3]);
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_ALWAYS, LAVA_RENDER_STENCIL_WAX, 0xff);
    glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    /* Closed and wound counter-clockwise seen from outside (the ABI's rule for meshes, and
       the core's surfaces): back faces are hidden, and culling them halves the wax's cost. */
    glEnable(GL_CULL_FACE);
    /* Wax whose triangles span a few pixels is lit per vertex: the same lighting, and at the
       surface's 8 pixels a cell it changes a 600x900 frame's pixels by more than 16/255 in
       about 90 of 540 000 (highlights a little softer) for 0.9 ms less a frame on llvmpipe,
       whose per-pixel work on so many small triangles was most of the wax's cost. */
    int per_vertex = s->wax_cell_pixels > 0.0f &&
                     s->wax_cell_pixels <= LAVA_RENDER_VERTEX_LIT_PIXELS;
    const lit_program *p =
        lava_render_use_lit(r, per_vertex ? MODE_WAX_VERTEX : MODE_WAX, s, fl, NULL);
    uniform_rgb(p->colour, s->wax);
    uniform_rgb(p->colour2, s->wax_hot);
    glUniform1f(p->atten, 0.6f * r->glass_height);
    lava_render_mesh_draw(&r->wax);
    stage_end(r, LAVA_STAGE_WAX);
    glDisable(GL_CULL_FACE);
    glStencilFunc(GL_EQUAL, LAVA_RENDER_STENCIL_WAX, 0xff);
    glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    lava_render_layer(r, r->cache.glass);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_STENCIL_TEST);
    glDisable(GL_SCISSOR_TEST);
    stage_end(r, LAVA_STAGE_GLASS);
}

/* The light grid as the 3D texture the lit look samples, filled once per grid; left bound
   to its unit. */
static void upload_light(lava_render *r, const lava_scene *s)
{
    glActiveTexture(GL_TEXTURE0 + UNIT_LIGHT);
    if (!r->light_tex) {
        glGenTextures(1, &r->light_tex);
        glBindTexture(GL_TEXTURE_3D, r->light_tex);
        glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_3D, GL_TEXTURE_WRAP_R, GL_CLAMP_TO_EDGE);
    }
    glBindTexture(GL_TEXTURE_3D, r->light_tex);
    const lava_lamp_light *l = s->lamp_light;
    if (lava_render_look_lit(s) && (!r->light_filled || l->serial != r->light_serial)) {
        glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
        if (!r->light_filled)
            glTexImage3D(GL_TEXTURE_3D, 0, GL_R8, LAVA_LIGHT_ACROSS, LAVA_LIGHT_UP,
                         LAVA_LIGHT_ACROSS, 0, GL_RED, GL_UNSIGNED_BYTE, l->transmission);
        else
            glTexSubImage3D(GL_TEXTURE_3D, 0, 0, 0, 0, LAVA_LIGHT_ACROSS, LAVA_LIGHT_UP,
                            LAVA_LIGHT_ACROSS, GL_RED, GL_UNSIGNED_BYTE, l->transmission);
        glPixelStorei(GL_UNPACK_ALIGNMENT, 4);
        r->light_filled = 1;
        r->light_serial = l->serial;
    }
    glActiveTexture(GL_TEXTURE0);
}

/* Draws the lamp into the view cache again when what it depends on (lava_render_view_key)
   changed since it was drawn. */
static void draw_view_cache(lava_render *r, const lava_scene *s, const frame_lights *fl,
                            int width, int height)
{
    view_cache *c = &r->cache;
    float key[VIEW_KEY_FLOATS];
    lava_render_view_key(r, s, width, height, key);
    if (!c->valid || memcmp(key, c->key, sizeof key) != 0) {
        draw_lamp(r, s, fl, width, height);
        memcpy(c->key, key, sizeof key);
        c->valid = 1;
        lava_render_rects_all(&c->dirty, width, height);
    }
}

/* Copies the work image into the caller's framebuffer `target`: what changed (this frame's
   and the last frame's rectangles) or, unless that framebuffer still holds the last frame,
   all of it; records what it copied in r->changed. */
static void draw_copy_out(lava_render *r, rect_set *changed, GLint target, int width,
                          int height)
{
    view_cache *c = &r->cache;
    /* Into a framebuffer that still holds the last frame, only what changed is copied. */
    for (int i = 0; i < c->dirty.n; i++)
        lava_render_rects_add(changed, c->dirty.r[i]);
    if (!(r->target_synced && target == 0 && r->target_w == width && r->target_h == height))
        lava_render_rects_all(changed, width, height);
    r->target_synced = 0;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, c->work.fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, (GLuint)target);
    r->changed.n = changed->n;
    int ox = target == 0 ? r->target_x : 0, oy = target == 0 ? r->target_y : 0;
    for (int i = 0; i < changed->n; i++) {
        /* Upside down, work rows y..y+h are the target's height-y-h..height-y. */
        const int *k = changed->r[i];
        int tx = ox + k[0];
        int ty = oy + (r->upside_down ? height - k[1] - k[3] : k[1]);
        glBlitFramebuffer(k[0], r->upside_down ? k[1] + k[3] : k[1], k[0] + k[2],
                          r->upside_down ? k[1] : k[1] + k[3], tx, ty, tx + k[2], ty + k[3],
                          GL_COLOR_BUFFER_BIT, GL_NEAREST);
        const int t[4] = { tx, ty, k[2], k[3] };
        memcpy(r->changed.r[i], t, sizeof t);
    }
    glFrontFace(GL_CCW);
    glBindFramebuffer(GL_FRAMEBUFFER, (GLuint)target);
}

/* Each frame copies the cached lamp into the work framebuffer where the last frame drew,
   draws what changes (wax, diagnostics, text) there and copies the result into the
   caller's framebuffer: all of it, or, into a framebuffer that keeps its pixels
   (lava_render_keep_target), only what changed. The lamp is drawn again only when the
   view, the lamp or the image size changed: at 600x900 on llvmpipe it cost about 20 ms,
   the copies cost about 1. */
int lava_render_draw(lava_render *r, const lava_scene *s, int width, int height,
                     char *err, size_t err_size)
{
    if (!r || !s) {
        lava_fail(err, err_size, "nothing to draw (no %s)", r ? "scene" : "renderer");
        return -1;
    }
    if (width <= 0 || height <= 0)
        return 0;   /* a zero-sized (minimised) drawable: nothing to do */
    /* A timed frame starts with the GL's earlier work finished. */
    r->timing = r->time_next;
    r->time_next = 0;
    if (r->timing) {
        glFinish();
        r->stage_mark = wall_seconds();
    }
    if (!r->have_lamp || s->lamp_serial != r->lamp_serial) {
        if (lava_render_upload_lamp(r, s, err, err_size) != 0)
            return -1;
    }
    const lava_geometry *wax = s->wax_mesh;
    if (wax && wax->index_count > 0 && !lava_render_geometry_ok(wax, "wax", err, err_size))
        return -1;

    GLint target = 0;
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
    if (lava_render_cache_size(r, width, height, err, err_size) != 0) {
        glBindFramebuffer(GL_FRAMEBUFFER, (GLuint)target);
        return -1;
    }
    view_cache *c = &r->cache;
    glViewport(0, 0, width, height);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LESS);
    glDisable(GL_BLEND);
    glDisable(GL_CULL_FACE);
    /* Into a window the frame is composed upside down and the copy into it turns it the
       right way up: Mesa keeps a window's rows top first but an FBO's bottom first, so that
       copy is a plain memory copy, and a straight one a full-screen draw (3.3 of the 4 ms it
       took at 600x900 on llvmpipe). Into an FBO, the straight copy is the plain one. Turning
       y turns the winding too. */
    r->upside_down = target == 0;
    memcpy(r->projection, s->projection, sizeof r->projection);
    if (r->upside_down)
        for (int col = 0; col < 4; col++)
            r->projection[col * 4 + 1] = -r->projection[col * 4 + 1];
    glFrontFace(r->upside_down ? GL_CW : GL_CCW);

    frame_lights fl;
    frame_lights_of(s, &fl);
    lava_render_room_glow(r, s, &fl, width, height);
    upload_light(r, s);
    draw_view_cache(r, s, &fl, width, height);
    lava_render_relight_room(r, s, &fl, width, height);
    stage_end(r, LAVA_STAGE_LAMP);
    /* What changes in the work image: what the last frame drew on the lamp, put back now
       (colour, depth, and the stencil's zeros), and what this one draws. */
    rect_set changed = c->dirty;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, c->lamp.fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, c->work.fbo);
    for (int i = 0; i < c->dirty.n; i++) {
        const int *d = c->dirty.r[i];
        glBlitFramebuffer(d[0], d[1], d[0] + d[2], d[1] + d[3], d[0], d[1], d[0] + d[2],
                          d[1] + d[3],
                          GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT | GL_STENCIL_BUFFER_BIT,
                          GL_NEAREST);
    }
    c->dirty.n = 0;
    glBindFramebuffer(GL_FRAMEBUFFER, c->work.fbo);
    stage_end(r, LAVA_STAGE_CACHE_COPY);
    lava_render_draw_liquid_light(r, s, &fl, width, height);
    stage_end(r, LAVA_STAGE_LIGHT);
    int rect[4];
    if (wax && wax->index_count > 0 && wax_rect(r, s, width, height, rect)) {
        draw_wax(r, s, &fl, rect);
        lava_render_rects_add(&c->dirty, rect);
    }
    lava_render_draw_bloom(r, s, width, height);
    stage_end(r, LAVA_STAGE_EFFECTS);
    if ((s->points && s->point_count) || (s->lines && s->line_count) ||
        (s->boxes && s->box_count)) {
        lava_render_rects_all(&c->dirty, width, height);
        lava_render_draw_diagnostics(r, s, height);
    }
    if (s->overlay_text && s->overlay_text[0])
        lava_render_draw_text(r, s, width, height, &c->dirty);
    glBindVertexArray(0);
    glUseProgram(0);
    stage_end(r, LAVA_STAGE_OVERLAY);
    draw_copy_out(r, &changed, target, width, height);
    stage_end(r, LAVA_STAGE_COPY_OUT);
    r->stage_frames += r->timing;
    r->timing = 0;

    GLenum e = glGetError();
    if (e != GL_NO_ERROR) {
        lava_fail(err, err_size, "GL error 0x%04x while drawing", (unsigned)e);
        while (glGetError() != GL_NO_ERROR)
            ;
        return -1;
    }
    r->target_synced = target == 0 && r->keep_target;
    r->target_w = width;
    r->target_h = height;
    return 0;
}

void lava_render_set_target_origin(lava_render *r, int x, int y)
{
    if (!r)
        return;
    r->target_x = x;
    r->target_y = y;
    r->target_synced = 0;
}

void lava_render_keep_target(lava_render *r, int keeps)
{
    if (!r)
        return;
    r->keep_target = keeps;
    if (!keeps)
        r->target_synced = 0;
}

int lava_render_changed(const lava_render *r, int rects[LAVA_RENDER_RECTS][4])
{
    if (!r)
        return 0;
    memcpy(rects, r->changed.r, (size_t)r->changed.n * sizeof r->changed.r[0]);
    return r->changed.n;
}
