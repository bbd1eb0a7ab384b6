/* The renderer's overlay text: the built-in 5x7 font as a texture, drawn as quads with a
   shadow. */
#include "render_internal.h"

#include <string.h>

/* ---- Font ----------------------------------------------------------------------------------- */

#define FONT_CELL_W (LAVA_FONT_W + 1)
#define FONT_CELL_H (LAVA_FONT_H + 1)
#define FONT_TEX_W (FONT_CELL_W * LAVA_FONT_COUNT)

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

/* The text from the top left, with its shadow; adds the pixels it covers to dirty. */
void lava_render_draw_text(lava_render *r, const char *text, int width, int height,
                                  rect_set *dirty)
{
    int scale = 1 + (width < height ? width : height) / 400;
    float x0 = 4.0f * scale, x = x0, y = 4.0f * scale;
    float cw = (float)(FONT_CELL_W * scale), ch = (float)(FONT_CELL_H * scale);
    float right = 0.0f, bottom = 0.0f;
    int n = 0;
    for (const char *c = text; *c && n < TEXT_MAX_CHARS; c++) {
        if (*c == '\n') {
            x = x0;
            y += ch + scale;
            continue;
        }
        int code = (unsigned char)*c;
        if (code < LAVA_FONT_FIRST || code >= LAVA_FONT_FIRST + LAVA_FONT_COUNT)
            code = '?';
        if (code != ' ') {
            float u0 = (float)((code - LAVA_FONT_FIRST) * FONT_CELL_W) / FONT_TEX_W;
            float u1 = u0 + (float)LAVA_FONT_W / FONT_TEX_W;
            float v1 = (float)LAVA_FONT_H / FONT_CELL_H;
            float gw = (float)(LAVA_FONT_W * scale), gh = (float)(LAVA_FONT_H * scale);
            float q[6][4] = {
                { x, y, u0, 0.0f }, { x + gw, y, u1, 0.0f }, { x + gw, y + gh, u1, v1 },
                { x, y, u0, 0.0f }, { x + gw, y + gh, u1, v1 }, { x, y + gh, u0, v1 } };
            memcpy(&r->text_data[n * 24], q, sizeof q);
            n++;
            right = x + gw > right ? x + gw : right;
            bottom = y + gh > bottom ? y + gh : bottom;
        }
        x += cw;
    }
    if (n == 0)
        return;
    /* Rows counted from the top; the framebuffer's from the bottom unless composed upside
       down. The shadow lies scale pixels right and down; one pixel of margin. */
    int left = 4 * scale - 1, top = 4 * scale - 1;
    int x1 = (int)right + scale + 1, y1 = (int)bottom + scale + 1;
    x1 = x1 < width ? x1 : width;
    y1 = y1 < height ? y1 : height;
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
    /* A dark shadow first keeps the text readable on any background. */
    glUniform2f(r->tu.offset, (float)scale, (float)scale);
    glUniform3f(r->tu.colour, 0.0f, 0.0f, 0.0f);
    glDrawArrays(GL_TRIANGLES, 0, n * 6);
    glUniform2f(r->tu.offset, 0.0f, 0.0f);
    glUniform3f(r->tu.colour, 0.95f, 0.95f, 0.9f);
    glDrawArrays(GL_TRIANGLES, 0, n * 6);
    glBindTexture(GL_TEXTURE_2D, 0);
    glEnable(GL_DEPTH_TEST);
}
