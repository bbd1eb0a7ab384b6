/* The full look's bloom (render.h): light scattered about the bright parts of the lamp (wax
   by the bulb, the bulb's opening, the lit liquid), as a camera or an eye sees it in a dark
   room. Each frame, over the lamp's rectangle only: its bright parts taken down to a small
   image (one texel to BLOOM_SCALE pixels a side), blurred across and up, and laid over the
   frame with a screen blend, which brightens without ever clipping. */
#include "render_internal.h"

#include <string.h>

/* The small image is the frame divided by this a side, at least 2: its 9-tap blur reaches
   4 of its texels, about 2% of the frame's height, whatever the size. */
static int bloom_scale(int height)
{
    int s = height / 225;
    return s < 2 ? 2 : s;
}

#define BLOOM_REACH 5   /* texels of the small image the blur can spread light, and one */

/* The bright parts: four bilinear taps cover the frame's pixels under a texel; light past a
   knee (its luminance over 0.5) is kept, more of it the brighter. */
static const char *const bright_fs =
    "#version 330 core\n"
    "uniform sampler2D u_src;\n"
    "uniform vec2 u_texel;\n"    /* one pixel of the frame, in its texture's coordinates */
    "uniform float u_scale;\n"
    "out vec4 o_colour;\n"
    "void main() {\n"
    "    vec2 c = gl_FragCoord.xy * u_scale * u_texel;\n"
    "    vec2 o = 0.25 * u_scale * u_texel;\n"
    "    vec3 s = texture(u_src, c - o).rgb + texture(u_src, c + vec2(o.x, -o.y)).rgb\n"
    "           + texture(u_src, c + vec2(-o.x, o.y)).rgb + texture(u_src, c + o).rgb;\n"
    "    s *= 0.25;\n"
    "    float l = dot(s, vec3(0.3, 0.55, 0.15));\n"
    "    float k = clamp((l - 0.5) / 0.4, 0.0, 1.0);\n"
    "    o_colour = vec4(s * (k * k), 1.0);\n"
    "}\n";

/* A 9-tap Gaussian (sigma 2 texels) along u_step. */
static const char *const blur_fs =
    "#version 330 core\n"
    "uniform sampler2D u_src;\n"
    "uniform vec2 u_step;\n"
    "out vec4 o_colour;\n"
    "void main() {\n"
    "    ivec2 p = ivec2(gl_FragCoord.xy);\n"
    "    ivec2 d = ivec2(u_step);\n"
    "    const float w[5] = float[](0.2042, 0.1802, 0.1238, 0.0663, 0.0276);\n"
    "    vec3 s = texelFetch(u_src, p, 0).rgb * w[0];\n"
    "    for (int i = 1; i < 5; i++)\n"
    "        s += (texelFetch(u_src, p + d * i, 0).rgb +\n"
    "              texelFetch(u_src, p - d * i, 0).rgb) * w[i];\n"
    "    o_colour = vec4(s, 1.0);\n"
    "}\n";

/* The glow over the frame, read between the small image's texels. */
static const char *const glow_fs =
    "#version 330 core\n"
    "uniform sampler2D u_src;\n"
    "uniform vec2 u_size;\n"      /* the small image's size, in the frame's pixels */
    "uniform float u_strength;\n"
    "out vec4 o_colour;\n"
    "void main() {\n"
    "    vec3 g = texture(u_src, gl_FragCoord.xy / u_size).rgb * u_strength;\n"
    "    o_colour = vec4(min(g, vec3(1.0)), 0.0);\n"
    "}\n";

int lava_render_bloom_init(lava_render *r, char *err, size_t err_size)
{
    render_bloom *b = &r->bloom;
    b->bright = lava_render_program(NULL, lava_render_fullscreen_vs, bright_fs, "bloom's bright pass", err,
                                    err_size);
    b->blur = b->bright ? lava_render_program(NULL, lava_render_fullscreen_vs, blur_fs, "bloom's blur", err,
                                              err_size) : 0;
    b->glow = b->blur ? lava_render_program(NULL, lava_render_fullscreen_vs, glow_fs, "bloom", err, err_size)
                      : 0;
    if (!b->glow)
        return -1;
    b->bright_src = glGetUniformLocation(b->bright, "u_src");
    b->bright_texel = glGetUniformLocation(b->bright, "u_texel");
    b->bright_scale = glGetUniformLocation(b->bright, "u_scale");
    b->blur_src = glGetUniformLocation(b->blur, "u_src");
    b->blur_step = glGetUniformLocation(b->blur, "u_step");
    b->glow_src = glGetUniformLocation(b->glow, "u_src");
    b->glow_size = glGetUniformLocation(b->glow, "u_size");
    b->glow_strength = glGetUniformLocation(b->glow, "u_strength");
    glGenSamplers(1, &b->linear);
    glSamplerParameteri(b->linear, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
    glSamplerParameteri(b->linear, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
    glSamplerParameteri(b->linear, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
    glSamplerParameteri(b->linear, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
    return 0;
}

static void images_free(render_bloom *b)
{
    for (int i = 0; i < 2; i++) {
        if (b->fbo[i])
            glDeleteFramebuffers(1, &b->fbo[i]);
        if (b->tex[i])
            glDeleteTextures(1, &b->tex[i]);
        b->fbo[i] = b->tex[i] = 0;
    }
    b->w = b->h = 0;
}

void lava_render_bloom_free(lava_render *r)
{
    render_bloom *b = &r->bloom;
    images_free(b);
    GLuint programs[3] = { b->bright, b->blur, b->glow };
    for (int i = 0; i < 3; i++)
        if (programs[i])
            glDeleteProgram(programs[i]);
    if (b->linear)
        glDeleteSamplers(1, &b->linear);
    memset(b, 0, sizeof *b);
}

/* The two small images for a frame of this size; 0 when they cannot be made. */
static int images_size(render_bloom *b, int w, int h)
{
    if (b->fbo[0] && b->w == w && b->h == h)
        return 1;
    images_free(b);
    for (int i = 0; i < 2; i++) {
        glGenTextures(1, &b->tex[i]);
        glBindTexture(GL_TEXTURE_2D, b->tex[i]);
        glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, NULL);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
        glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
        glGenFramebuffers(1, &b->fbo[i]);
        glBindFramebuffer(GL_FRAMEBUFFER, b->fbo[i]);
        glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, b->tex[i],
                               0);
        if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
            images_free(b);
            glBindTexture(GL_TEXTURE_2D, 0);
            return 0;
        }
    }
    glBindTexture(GL_TEXTURE_2D, 0);
    b->w = w;
    b->h = h;
    return 1;
}

/* Draws the bound program (its u_src at src) over the scissor box, reading tex. */
static void draw_over(GLint src, GLuint tex, GLuint sampler, GLuint vao)
{
    glUniform1i(src, 0);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, tex);
    glBindSampler(0, sampler);
    glBindVertexArray(vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindSampler(0, 0);
    glBindTexture(GL_TEXTURE_2D, 0);
}

void lava_render_draw_bloom(lava_render *r, const lava_scene *s, int width, int height)
{
    render_bloom *b = &r->bloom;
    if (!lava_render_effect(s, LAVA_EFFECT_BLOOM) || !b->glow)
        return;
    int k = bloom_scale(height);
    int bw = (width + k - 1) / k, bh = (height + k - 1) / k;
    if (!images_size(b, bw, bh))
        return;
    /* The lamp's bright parts lie in the bottle and at the bulb's opening under it. */
    float rad = r->glass_radius;
    const float lo[3] = { -rad, -0.5f * rad, -rad }, hi[3] = { rad, r->glass_height, rad };
    int rect[4];
    if (!lava_render_box_rect(r, s, lo, hi, width, height, rect))
        return;
    int x0 = rect[0] / k - BLOOM_REACH, y0 = rect[1] / k - BLOOM_REACH;
    int x1 = (rect[0] + rect[2]) / k + 1 + BLOOM_REACH;
    int y1 = (rect[1] + rect[3]) / k + 1 + BLOOM_REACH;
    x0 = x0 < 0 ? 0 : x0;
    y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > bw ? bw : x1;
    y1 = y1 > bh ? bh : y1;
    if (x1 <= x0 || y1 <= y0)
        return;

    glDisable(GL_DEPTH_TEST);
    glDisable(GL_BLEND);
    glViewport(0, 0, bw, bh);
    /* The small images start black: the blur reads past what the bright pass wrote. */
    for (int i = 0; i < 2; i++) {
        glBindFramebuffer(GL_FRAMEBUFFER, b->fbo[i]);
        glClearColor(0.0f, 0.0f, 0.0f, 1.0f);
        glClear(GL_COLOR_BUFFER_BIT);
    }
    glEnable(GL_SCISSOR_TEST);
    /* The bright parts where the lamp is, then blurred into the rest of the rectangle. */
    glScissor(rect[0] / k, rect[1] / k, rect[2] / k + 1, rect[3] / k + 1);
    glBindFramebuffer(GL_FRAMEBUFFER, b->fbo[0]);
    glUseProgram(b->bright);
    glUniform2f(b->bright_texel, 1.0f / (float)width, 1.0f / (float)height);
    glUniform1f(b->bright_scale, (float)k);
    draw_over(b->bright_src, r->cache.work.colour, b->linear, r->layer_vao);
    glScissor(x0, y0, x1 - x0, y1 - y0);
    const float steps[2][2] = { { 1.0f, 0.0f }, { 0.0f, 1.0f } };
    for (int pass = 0; pass < 2; pass++) {
        glBindFramebuffer(GL_FRAMEBUFFER, b->fbo[1 - pass]);
        glUseProgram(b->blur);
        glUniform2f(b->blur_step, steps[pass][0], steps[pass][1]);
        draw_over(b->blur_src, b->tex[pass], 0, r->layer_vao);
    }

    /* Over the frame: dst + g (1 - dst), its coverage kept. */
    glBindFramebuffer(GL_FRAMEBUFFER, r->cache.work.fbo);
    glViewport(0, 0, width, height);
    int full[4] = { x0 * k, y0 * k, (x1 - x0) * k, (y1 - y0) * k };
    if (full[0] + full[2] > width)
        full[2] = width - full[0];
    if (full[1] + full[3] > height)
        full[3] = height - full[1];
    glScissor(full[0], full[1], full[2], full[3]);
    glEnable(GL_BLEND);
    glBlendFuncSeparate(GL_ONE_MINUS_DST_COLOR, GL_ONE, GL_ZERO, GL_ONE);
    glUseProgram(b->glow);
    glUniform2f(b->glow_size, (float)(bw * k), (float)(bh * k));
    glUniform1f(b->glow_strength, 0.9f);
    draw_over(b->glow_src, b->tex[0], 0, r->layer_vao);
    glDisable(GL_BLEND);
    glDisable(GL_SCISSOR_TEST);
    glEnable(GL_DEPTH_TEST);
    lava_render_rects_add(&r->cache.dirty, full);
}
