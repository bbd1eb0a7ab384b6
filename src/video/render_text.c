/* The renderer's overlay text: the built-in 5x7 font as a texture, drawn as quads with a
   shadow. */
#include "render_internal.h"

#include <string.h>

/* ---- Font ----------------------------------------------------------------------------------- */

#define FONT_CELL_W (LAVA_FONT_W + 1)
#define FONT_CELL_H (LAVA_FONT_H + 1)
/* The glyphs, then one solid cell (a menu's panel is drawn with it). */
#define FONT_TEX_W (FONT_CELL_W * (LAVA_FONT_COUNT + 1))

void lava_render_font_init(lava_render *r)
{
    static unsigned char pixels[FONT_CELL_H][FONT_TEX_W];
    memset(pixels, 0, sizeof pixels);
    for (int i = 0; i < LAVA_FONT_COUNT; i++) {
        unsigned char rows[LAVA_FONT_H];
        lava_font_glyph(LAVA_FONT_FIRST + i, rows);
        for (int y = 0; y < LAVA_FONT_H; y++)
            for (int x = 0; x < LAVA_FONT_W; x++)
                if (rows[y] & (1u << (LAVA_FONT_W - 1 - x)))
                    pixels[y][i * FONT_CELL_W + x] = 255;
    }
    for (int y = 0; y < FONT_CELL_H; y++)
        memset(&pixels[y][LAVA_FONT_COUNT * FONT_CELL_W], 255, FONT_CELL_W);
    glGenTextures(1, &r->font_tex);
    glBindTexture(GL_TEXTURE_2D, r->font_tex);
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_R8, FONT_TEX_W, FONT_CELL_H, 0, GL_RED,
                 GL_UNSIGNED_BYTE, pixels);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    glBindTexture(GL_TEXTURE_2D, 0);

    glGenVertexArrays(1, &r->text_vao);
    glGenBuffers(1, &r->text_vbo);
    glBindVertexArray(r->text_vao);
    glBindBuffer(GL_ARRAY_BUFFER, r->text_vbo);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)sizeof r->text_data, NULL, GL_STREAM_DRAW);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float), (const void *)0);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 2, GL_FLOAT, GL_FALSE, 4 * sizeof(float),
                          (const void *)(2 * sizeof(float)));
    glBindVertexArray(0);
}

/* A menu's panel: this dark (opaque: the text is read against it alone), this many font
   pixels round the text. */
#define PANEL_GREY 0.07f
#define PANEL_PAD 4

void lava_render_text_layout(const char *text, int panel, int asked_scale, int width,
                             int height, lava_text_layout *out)
{
    int lines = 1, cols = 0, col = 0;
    for (const char *c = text; *c; c++) {
        if (*c == '\n') {
            lines++;
            col = 0;
        } else if (++col > cols) {
            cols = col;
        }
    }
    int scale = asked_scale > 0 ? asked_scale : 1 + (width < height ? width : height) / 400;
    /* A menu is made smaller until its widest line fits the window. */
    while (panel && scale > 1 && (cols * FONT_CELL_W + 2 * PANEL_PAD) * scale > width)
        scale--;
    memset(out, 0, sizeof *out);
    out->scale = scale;
    out->lines = lines;
    out->pitch = (FONT_CELL_H + 1) * scale;
    out->panel = panel;
    if (!panel) {
        out->x = out->y = 4 * scale;
        return;
    }
    out->panel_w = (cols * FONT_CELL_W - 1 + 2 * PANEL_PAD) * scale;
    out->panel_h = lines * out->pitch - scale + 2 * PANEL_PAD * scale;
    out->panel_x = (width - out->panel_w) / 2;
    out->panel_y = (height - out->panel_h) / 2;
    out->x = out->panel_x + PANEL_PAD * scale;
    out->y = out->panel_y + PANEL_PAD * scale;
}

int lava_render_text_line_at(const lava_text_layout *t, int x, int y)
{
    if (t->scale <= 0 || y < t->y || x < (t->panel ? t->panel_x : 0) ||
        (t->panel && (x >= t->panel_x + t->panel_w || y >= t->panel_y + t->panel_h)))
        return -1;
    return (y - t->y) / t->pitch;
}

/* One quad of the font texture's cell `cell` (LAVA_FONT_COUNT: the solid one) at x, y. */
static void put_quad(float *q, float x, float y, float w, float h, int cell)
{
    float u0 = (float)(cell * FONT_CELL_W) / FONT_TEX_W;
    float u1 = u0 + (float)LAVA_FONT_W / FONT_TEX_W;
    float v1 = (float)LAVA_FONT_H / FONT_CELL_H;
    float quad[6][4] = {
        { x, y, u0, 0.0f }, { x + w, y, u1, 0.0f }, { x + w, y + h, u1, v1 },
        { x, y, u0, 0.0f }, { x + w, y + h, u1, v1 }, { x, y + h, u0, v1 } };
    memcpy(q, quad, sizeof quad);
}

void lava_render_draw_text(lava_render *r, const lava_scene *s, int width, int height,
                           rect_set *dirty)
{
    lava_text_layout layout, *t = &layout;
    lava_render_text_layout(s->overlay_text, s->overlay_panel, s->overlay_scale, width,
                            height, t);
    int scale = t->scale;
    float x = (float)t->x, y = (float)t->y;
    float cw = (float)(FONT_CELL_W * scale);
    float right = 0.0f, bottom = 0.0f;
    int n = t->panel ? 1 : 0;   /* the panel's quad goes first */
    for (const char *c = s->overlay_text; *c && n < TEXT_MAX_CHARS; c++) {
        if (*c == '\n') {
            x = (float)t->x;
            y += (float)t->pitch;
            continue;
        }
        int code = (unsigned char)*c;
        if (code < LAVA_FONT_FIRST || code >= LAVA_FONT_FIRST + LAVA_FONT_COUNT)
            code = '?';
        if (code != ' ') {
            float gw = (float)(LAVA_FONT_W * scale), gh = (float)(LAVA_FONT_H * scale);
            put_quad(&r->text_data[n * 24], x, y, gw, gh, code - LAVA_FONT_FIRST);
            n++;
            right = x + gw > right ? x + gw : right;
            bottom = y + gh > bottom ? y + gh : bottom;
        }
        x += cw;
    }
    if (n == (t->panel ? 1 : 0))
        return;
    /* Rows counted from the top; the framebuffer's from the bottom unless composed upside
       down. The shadow lies scale pixels right and down; one pixel of margin. */
    int left = t->x - 1, top = t->y - 1;
    int x1 = (int)right + scale + 1, y1 = (int)bottom + scale + 1;
    if (t->panel) {
        put_quad(r->text_data, (float)t->panel_x, (float)t->panel_y, (float)t->panel_w,
                 (float)t->panel_h, LAVA_FONT_COUNT);
        left = t->panel_x;
        top = t->panel_y;
        x1 = t->panel_x + t->panel_w;
        y1 = t->panel_y + t->panel_h;
    }
    left = left > 0 ? left : 0;
    top = top > 0 ? top : 0;
    x1 = x1 < width ? x1 : width;
    y1 = y1 < height ? y1 : height;
    if (x1 <= left || y1 <= top)
        return;
    const int box[4] = { left, r->upside_down ? top : height - y1, x1 - left, y1 - top };
    lava_render_rects_add(dirty, box);
    glDisable(GL_DEPTH_TEST);
    glUseProgram(r->text);
    glUniform2f(r->tu.viewport, (float)width, (float)height);
    glUniform1i(r->tu.font, 0);
    glUniform1f(r->tu.up, r->upside_down ? -1.0f : 1.0f);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, r->font_tex);
    glBindVertexArray(r->text_vao);
    glBindBuffer(GL_ARRAY_BUFFER, r->text_vbo);
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)sizeof r->text_data, NULL, GL_STREAM_DRAW);
    glBufferSubData(GL_ARRAY_BUFFER, 0, (GLsizeiptr)(n * 24 * sizeof(float)), r->text_data);
    int first = 0;
    glUniform2f(r->tu.offset, 0.0f, 0.0f);
    if (t->panel) {
        glUniform3f(r->tu.colour, PANEL_GREY, PANEL_GREY, PANEL_GREY);
        glDrawArrays(GL_TRIANGLES, 0, 6);
        first = 1;
    }
    /* A dark shadow first keeps the text readable on any background. */
    glUniform2f(r->tu.offset, (float)scale, (float)scale);
    glUniform3f(r->tu.colour, 0.0f, 0.0f, 0.0f);
    glDrawArrays(GL_TRIANGLES, first * 6, (n - first) * 6);
    glUniform2f(r->tu.offset, 0.0f, 0.0f);
    glUniform3f(r->tu.colour, 0.95f, 0.95f, 0.9f);
    glDrawArrays(GL_TRIANGLES, first * 6, (n - first) * 6);
    glBindTexture(GL_TEXTURE_2D, 0);
    glEnable(GL_DEPTH_TEST);
}
