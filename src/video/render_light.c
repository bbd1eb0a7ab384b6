/* The lit look's light that follows the wax (render.h): the liquid's glow, drawn each frame
   as a sheet of triangles across the bottle lit per vertex from the light grid; the pool of
   light on the table and the glow on the room behind the lamp, kept in the view cache and
   drawn there again only when they change visibly. */
#include "render_internal.h"
#include "lamp_light.h"

#include <math.h>
#include <string.h>

/* The lit look's table light moves in steps of this much in a channel at its brightest:
   invisible (a whole pool of light two levels brighter), and the cached table is drawn again
   only when it steps (a frame's table is a function of that frame's light, whatever was
   drawn before). Steps of one level came four times a second on the default lamp. */
#define TABLE_LIGHT_STEP (2.0f / 255.0f)

static float table_step(float c)
{
    return floorf(c / TABLE_LIGHT_STEP + 0.5f) * TABLE_LIGHT_STEP;
}

void lava_render_light_init(lava_render *r)
{
    lava_render_coloured_vertices(&r->sheet_vao, &r->sheet_vbo);
    glBindBuffer(GL_ARRAY_BUFFER, r->sheet_vbo);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(SHEET_VERTICES * DIAG_FLOATS * sizeof(float)),
                 NULL, GL_STREAM_DRAW);
}

void lava_render_light_free(lava_render *r)
{
    if (r->sheet_vao)
        glDeleteVertexArrays(1, &r->sheet_vao);
    if (r->sheet_vbo)
        glDeleteBuffers(1, &r->sheet_vbo);
    r->sheet_vao = r->sheet_vbo = 0;
}

int lava_render_look_lit(const lava_scene *s)
{
    return s->look >= LAVA_LOOK_LIT && s->lamp_light;
}

#define OUTPUT_STEP (1.0f / 40.0f)

/* The light leaving the lamp: the bulb's and the liquid's glow, the plain look's fixed light;
   in the lit look as much as leaves the lamp past the wax (lava_lamp_light.output), turning
   towards the wax's colour as the wax covers the bulb (the light that gets through has
   passed through it). */
static lava_rgb lamp_emits(const lava_scene *s, const frame_lights *fl, int lit)
{
    float pw = fl->power;
    lava_rgb fixed = { 0.5f * fl->light.r + 0.5f * s->liquid_colour.r * pw,
                       0.5f * fl->light.g + 0.5f * s->liquid_colour.g * pw,
                       0.5f * fl->light.b + 0.5f * s->liquid_colour.b * pw };
    if (!lit)
        return fixed;
    /* In steps of OUTPUT_STEP: the table and the room step together, at most about twice a
       second on the default lamp, each step drawn into the view cache again. */
    float out = floorf(clamp01(s->lamp_light->output) / OUTPUT_STEP + 0.5f) * OUTPUT_STEP;
    float through = 0.5f * (1.0f - out);
    float k = 0.45f + 0.8f * out;
    lava_rgb hot = s->wax_hot;
    return (lava_rgb){ k * (fixed.r * (1.0f - through) + pw * hot.r * through),
                       k * (fixed.g * (1.0f - through) + pw * hot.g * through),
                       k * (fixed.b * (1.0f - through) + pw * hot.b * through) };
}

static lava_rgb light_share(lava_rgb c, float share)
{
    return (lava_rgb){ table_step(share * c.r), table_step(share * c.g),
                       table_step(share * c.b) };
}

lava_rgb lava_render_table_pool_fixed(const lava_scene *s, const frame_lights *fl)
{
    lava_rgb e = lamp_emits(s, fl, 0);
    return (lava_rgb){ 0.35f * e.r, 0.35f * e.g, 0.35f * e.b };
}

lava_rgb lava_render_table_pool(const lava_scene *s, const frame_lights *fl)
{
    if (!lava_render_effect(s, LAVA_EFFECT_ROOM))
        return lava_render_table_pool_fixed(s, fl);
    return light_share(lamp_emits(s, fl, 1), 0.35f);
}

/* The wall behind the lamp lit by it: a glow about the bottle that the lit look gives the
   background (none over a see-through widget's, which is the desktop), about the lower part
   of its axis, where the liquid glows most, and reaching about two bottle widths out from
   it: above the cap the room stays dark. */
#define ROOM_GLOW_SHARE 0.18f
#define ROOM_GLOW_REACH 2.2f
#define ROOM_GLOW_TOP 0.6f

void lava_render_room_glow(const lava_render *r, const lava_scene *s, frame_lights *fl,
                           int width, int height)
{
    fl->glow = (lava_rgb){ 0.0f, 0.0f, 0.0f };
    fl->glow_reach = 0.0f;
    memset(fl->glow_rect, 0, sizeof fl->glow_rect);
    if (!lava_render_effect(s, LAVA_EFFECT_ROOM) || s->transparent ||
        !(r->glass_height > 0.0f))
        return;
    float *a = fl->glow_a, *b = fl->glow_b;
    const float bottom[3] = { 0.0f, 0.0f, 0.0f };
    const float top[3] = { 0.0f, ROOM_GLOW_TOP * r->glass_height, 0.0f };
    if (!lava_render_project(r, s, bottom, width, height, a) ||
        !lava_render_project(r, s, top, width, height, b))
        return;
    float reach = ROOM_GLOW_REACH * r->glass_radius * hypotf(b[0] - a[0], b[1] - a[1]) /
                  (ROOM_GLOW_TOP * r->glass_height);
    float x0 = fmaxf(floorf(fminf(a[0], b[0]) - reach), 0.0f);
    float y0 = fmaxf(floorf(fminf(a[1], b[1]) - reach), 0.0f);
    float x1 = fminf(ceilf(fmaxf(a[0], b[0]) + reach), (float)width);
    float y1 = fminf(ceilf(fmaxf(a[1], b[1]) + reach), (float)height);
    if (!(reach > 1.0f) || !(x1 > x0) || !(y1 > y0))
        return;
    fl->glow = light_share(lamp_emits(s, fl, 1), ROOM_GLOW_SHARE);
    fl->glow_reach = reach;
    const int rect[4] = { (int)x0, (int)y0, (int)(x1 - x0), (int)(y1 - y0) };
    memcpy(fl->glow_rect, rect, sizeof rect);
}

/* Each pixel is written whole (the background and its glow), so drawing it again over an
   older glow leaves what drawing it once does. */
void lava_render_draw_room_glow(const lava_render *r, const lava_scene *s,
                                const frame_lights *fl)
{
    if (!(fl->glow_reach > 0.0f))
        return;
    lava_render_use_lit(r, MODE_ROOM, s, fl, NULL);
    const int *q = fl->glow_rect;
    glEnable(GL_SCISSOR_TEST);
    glScissor(q[0], q[1], q[2], q[3]);
    glEnable(GL_DEPTH_TEST);
    glDepthFunc(GL_LEQUAL);
    glDepthMask(GL_FALSE);
    glBindVertexArray(r->layer_vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glDepthMask(GL_TRUE);
    glDepthFunc(GL_LESS);
    glDisable(GL_SCISSOR_TEST);
}

void lava_render_table(const lava_render *r, const lava_scene *s, const frame_lights *fl,
                       lava_rgb pool)
{
    float model[16];
    float tr = lava_render_table_model(r, s, model);
    lava_rgb table = { s->background.r * 0.6f + 0.06f, s->background.g * 0.6f + 0.055f,
                       s->background.b * 0.6f + 0.05f };
    const lit_program *p = lava_render_use_lit(r, MODE_TABLE, s, fl, model);
    uniform_rgb(p->colour, table);
    uniform_rgb(p->colour2, pool);
    glUniform1f(p->table_radius, tr);
    glUniform1f(p->atten, lava_render_table_atten(r));
    lava_render_mesh_draw(&r->table);
}

static int same_rgb(lava_rgb a, lava_rgb b)
{
    return a.r == b.r && a.g == b.g && a.b == b.b;
}

/* When the table's light or the room's glow stepped, both are drawn again where they show:
   the bare table (its pixels marked in the cache's stencil) and the background (at the
   cleared depth); when the glow stepped, also those behind the glass (the table there at the
   plain look's fixed light, on its own depths: the glow reaches into its far edge), marked
   as drawn again, and the glass composed again over them. A frame's lamp is then a function
   of that frame's light, whatever was drawn before. */
void lava_render_relight_room(lava_render *r, const lava_scene *s, const frame_lights *fl,
                              int width, int height)
{
    if (!lava_render_look_lit(s))
        return;
    lava_rgb pool = lava_render_table_pool(s, fl);
    int glow_stepped = !same_rgb(fl->glow, r->room_glow);
    if (!glow_stepped && same_rgb(pool, r->table_pool))
        return;
    r->table_pool = pool;
    r->room_glow = fl->glow;
    view_cache *c = &r->cache;
    /* All of the table: however faint the light far out, a pixel there may round the other
       way. */
    int table[4] = { 0, 0, 0, 0 };
    if (lava_render_table_shown(s)) {
        float model[16];
        float tr = lava_render_table_model(r, s, model);
        const float lo[3] = { -tr, s->table_y, -tr }, hi[3] = { tr, s->table_y, tr };
        if (!lava_render_box_rect(r, s, lo, hi, width, height, table))
            memset(table, 0, sizeof table);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, c->lamp.fbo);
    glEnable(GL_STENCIL_TEST);
    glStencilOp(GL_KEEP, GL_KEEP, GL_REPLACE);
    if (table[2] > 0) {
        glEnable(GL_SCISSOR_TEST);
        glScissor(table[0], table[1], table[2], table[3]);
        glStencilFunc(GL_EQUAL, LAVA_RENDER_STENCIL_TABLE, LAVA_RENDER_STENCIL_TABLE);
        glStencilMask(0);
        glDisable(GL_DEPTH_TEST);
        lava_render_table(r, s, fl, pool);
        glEnable(GL_DEPTH_TEST);
        glDisable(GL_SCISSOR_TEST);
        lava_render_rects_add(&c->dirty, table);
    }
    /* The glass: the bottle's box; the table behind it is what the scissor keeps of it. */
    float rad = r->glass_radius;
    const float glo[3] = { -rad, 0.0f, -rad }, ghi[3] = { rad, r->glass_height, rad };
    int glass[4];
    if (glow_stepped && fl->glow_reach > 0.0f &&
        lava_render_box_rect(r, s, glo, ghi, width, height, glass)) {
        glStencilMask(LAVA_RENDER_STENCIL_REDRAWN);
        glStencilFunc(GL_ALWAYS, LAVA_RENDER_STENCIL_REDRAWN, 0);
        lava_render_draw_room_glow(r, s, fl);
        glEnable(GL_SCISSOR_TEST);
        glScissor(glass[0], glass[1], glass[2], glass[3]);
        if (table[2] > 0) {
            glStencilFunc(GL_EQUAL, LAVA_RENDER_STENCIL_GLASS | LAVA_RENDER_STENCIL_REDRAWN,
                          LAVA_RENDER_STENCIL_GLASS);
            glDepthFunc(GL_LEQUAL);
            glDepthMask(GL_FALSE);
            lava_render_table(r, s, fl, lava_render_table_pool_fixed(s, fl));
            glDepthMask(GL_TRUE);
            glDepthFunc(GL_LESS);
        }
        const unsigned both = LAVA_RENDER_STENCIL_GLASS | LAVA_RENDER_STENCIL_REDRAWN;
        glStencilMask(0);
        glStencilFunc(GL_EQUAL, (GLint)both, both);
        lava_render_compose_glass(r, glass);
        /* The marks cleared: glClear keeps to the stencil's write mask and the scissor. */
        const int *marked[2] = { fl->glow_rect, glass };
        glStencilMask(LAVA_RENDER_STENCIL_REDRAWN);
        glEnable(GL_SCISSOR_TEST);
        glClearStencil(0);
        for (int i = 0; i < 2; i++) {
            glScissor(marked[i][0], marked[i][1], marked[i][2], marked[i][3]);
            glClear(GL_STENCIL_BUFFER_BIT);
            lava_render_rects_add(&c->dirty, marked[i]);
        }
        glDisable(GL_SCISSOR_TEST);
    }
    glStencilMask(0xff);
    glDisable(GL_STENCIL_TEST);
}

/* The share of the liquid's glow that reaches the eye through the near glass at offset b
   from the axis (inner radius ri, outer ro): the liquid's opacity, less what the glass
   takes (more towards the outline, as draw_bottle_side's Fresnel term). */
static float seen_through_glass(const lava_scene *s, float b, float ro)
{
    float q = ro > 0.0f ? b / ro : 0.0f;
    float ndv = sqrtf(fmaxf(1.0f - q * q, 0.0f));
    float fr = 1.0f - ndv, g = clamp01(s->glass_opacity);
    float ag = g + (1.0f - g) * 0.6f * fr * fr * fr;
    return clamp01(s->liquid_opacity) * (1.0f - ag);
}

void lava_render_draw_liquid_light(lava_render *r, const lava_scene *s, const frame_lights *fl,
                                   int width, int height)
{
    if (!lava_render_effect(s, LAVA_EFFECT_LIQUID) || !s->liquid ||
        !(s->liquid_opacity > 0.0f) || !r->sheet_vao)
        return;
    float rad = r->glass_radius;
    const float lo[3] = { -rad, 0.0f, -rad }, hi[3] = { rad, r->glass_height, rad };
    int rect[4];
    if (!lava_render_box_rect(r, s, lo, hi, width, height, rect))
        return;
    /* The sheet stands through the axis square to the eye's direction; a sight line at
       offset b on it passes nearest the axis, halfway through the liquid, at b over the
       liquid's index (the lens: see render_shader.c), where the light is read. */
    float ex = s->eye[0], ez = s->eye[2], el = sqrtf(ex * ex + ez * ez);
    float side[2] = { 1.0f, 0.0f };
    if (el > 1e-3f) {
        side[0] = ez / el;
        side[1] = -ex / el;
    }
    float index = s->liquid_index > 1.0f ? s->liquid_index : 1.0f;
    const lava_lamp_light *l = s->lamp_light;
    float glow = 0.8f * fl->power, height_cm = r->glass_height;
    float below[SHEET_COLUMNS + 1][DIAG_FLOATS];
    float *v = r->sheet_data, *start = v;
    for (int j = 0; j <= SHEET_ROWS; j++) {
        float y = height_cm * (float)j / SHEET_ROWS;
        float ri = (float)lava_bottle_radius(&s->bottle, y), ro = ri + r->glass_thickness;
        float fall = glow * expf(-2.5f * y / height_cm);
        float row[SHEET_COLUMNS + 1][DIAG_FLOATS];
        for (int k = 0; k <= SHEET_COLUMNS; k++) {
            float b = ri * (2.0f * (float)k / SHEET_COLUMNS - 1.0f);
            const float at[3] = { side[0] * b / index, y, side[1] * b / index };
            float light = fall * lava_lamp_light_at(l, at) * seen_through_glass(s, b, ro);
            float *q = row[k];
            q[0] = side[0] * b;
            q[1] = y;
            q[2] = side[1] * b;
            q[3] = s->liquid_colour.r * light;
            q[4] = s->liquid_colour.g * light;
            q[5] = s->liquid_colour.b * light;
            q[6] = 0.0f;
        }
        if (j > 0)
            for (int k = 0; k < SHEET_COLUMNS; k++) {
                const float *quad[6] = { below[k], below[k + 1], row[k + 1],
                                         below[k], row[k + 1], row[k] };
                for (int c = 0; c < 6; c++)
                    for (int f = 0; f < DIAG_FLOATS; f++)
                        *v++ = quad[c][f];
            }
        memcpy(below, row, sizeof below);
    }
    GLsizei count = (GLsizei)((v - start) / DIAG_FLOATS);
    /* Light added, coverage kept: over the widget's see-through background the liquid stays
       as transparent as the cached lamp made it. */
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_ONE, GL_ONE, GL_ZERO, GL_ONE);
    glDepthMask(GL_FALSE);
    glUseProgram(r->diag);
    glUniformMatrix4fv(r->du.view, 1, GL_FALSE, s->view);
    glUniformMatrix4fv(r->du.proj, 1, GL_FALSE, r->projection);
    glUniform1f(r->du.scale, 1.0f);
    glUniform1i(r->du.round, 0);
    glBindVertexArray(r->sheet_vao);
    glBindBuffer(GL_ARRAY_BUFFER, r->sheet_vbo);
    glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)((size_t)count * DIAG_FLOATS * sizeof(float)),
                    start);
    glDrawArrays(GL_TRIANGLES, 0, count);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    lava_render_rects_add(&r->cache.dirty, rect);
}
