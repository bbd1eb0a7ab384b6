/* The lit look's light that follows the wax (render.h): the liquid's glow, drawn each frame
   as a sheet of triangles across the bottle lit per vertex from the light grid, and the pool
   of light on the table, kept in the view cache and drawn there again only when it changes
   visibly. */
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

/* The light on the table under the lamp: the bulb's light and the liquid's glow, the plain
   look's fixed share of both; in the lit look as much as leaves the lamp past the wax
   (lava_lamp_light.output), turning towards the wax's colour as the wax covers the bulb
   (the light that gets through has passed through it). */
lava_rgb lava_render_table_pool_fixed(const lava_scene *s, const frame_lights *fl)
{
    float pw = fl->power;
    return (lava_rgb){ 0.35f * (0.5f * fl->light.r + 0.5f * s->liquid_colour.r * pw),
                       0.35f * (0.5f * fl->light.g + 0.5f * s->liquid_colour.g * pw),
                       0.35f * (0.5f * fl->light.b + 0.5f * s->liquid_colour.b * pw) };
}

lava_rgb lava_render_table_pool(const lava_scene *s, const frame_lights *fl)
{
    lava_rgb pool = lava_render_table_pool_fixed(s, fl);
    if (!lava_render_look_lit(s))
        return pool;
    float pw = fl->power;
    float out = clamp01(s->lamp_light->output), through = 0.5f * (1.0f - out);
    float k = 0.45f + 0.8f * out;
    lava_rgb hot = s->wax_hot;
    return (lava_rgb){ table_step(k * (pool.r * (1.0f - through) + 0.35f * pw * hot.r * through)),
                       table_step(k * (pool.g * (1.0f - through) + 0.35f * pw * hot.g * through)),
                       table_step(k * (pool.b * (1.0f - through) + 0.35f * pw * hot.b * through)) };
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

void lava_render_relight_table(lava_render *r, const lava_scene *s, const frame_lights *fl,
                               int width, int height)
{
    if (!lava_render_look_lit(s) || !lava_render_table_shown(s))
        return;
    lava_rgb pool = lava_render_table_pool(s, fl), was = r->table_pool;
    if (pool.r == was.r && pool.g == was.g && pool.b == was.b)
        return;
    /* All of the table: however faint the light far out, a pixel there may round the other
       way, and the frame must be the one drawing everything anew gives. */
    r->table_pool = pool;
    float model[16];
    float tr = lava_render_table_model(r, s, model);
    const float lo[3] = { -tr, s->table_y, -tr }, hi[3] = { tr, s->table_y, tr };
    int rect[4];
    if (!lava_render_box_rect(r, s, lo, hi, width, height, rect))
        return;
    /* The table drawn again on the pixels where it shows bare, as the cache's stencil marks
       them (draw_lamp). */
    glBindFramebuffer(GL_FRAMEBUFFER, r->cache.lamp.fbo);
    glEnable(GL_SCISSOR_TEST);
    glScissor(rect[0], rect[1], rect[2], rect[3]);
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_EQUAL, LAVA_RENDER_STENCIL_TABLE, LAVA_RENDER_STENCIL_TABLE);
    glStencilMask(0);
    glDisable(GL_DEPTH_TEST);
    lava_render_table(r, s, fl, pool);
    glEnable(GL_DEPTH_TEST);
    glStencilMask(0xff);
    glDisable(GL_STENCIL_TEST);
    glDisable(GL_SCISSOR_TEST);
    lava_render_rects_add(&r->cache.dirty, rect);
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
    if (s->look < LAVA_LOOK_FULL || !s->lamp_light || !s->liquid ||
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
