/* The renderer's view cache: framebuffers for the lamp, the work image and the near glass,
   the key that says when the lamp must be drawn again, and the rectangles that changed. */
#include "render_internal.h"
#include "lavalamp/error.h"

#include <assert.h>
#include <string.h>

static void framebuffer_free(render_target *t)
{
    if (t->fbo)
        glDeleteFramebuffers(1, &t->fbo);
    if (t->colour)
        glDeleteTextures(1, &t->colour);
    if (t->depth)
        glDeleteRenderbuffers(1, &t->depth);
    memset(t, 0, sizeof *t);
}

void lava_render_cache_free(view_cache *c)
{
    framebuffer_free(&c->lamp);
    framebuffer_free(&c->work);
    if (c->glass_fbo)
        glDeleteFramebuffers(1, &c->glass_fbo);
    if (c->glass)
        glDeleteTextures(1, &c->glass);
    if (c->far_fbo)
        glDeleteFramebuffers(1, &c->far_fbo);
    if (c->far_glass)
        glDeleteTextures(1, &c->far_glass);
    c->glass_fbo = c->glass = c->far_fbo = c->far_glass = 0;
}

static void rect_hull(int out[4], const int a[4], const int b[4])
{
    int x1 = a[0] + a[2] > b[0] + b[2] ? a[0] + a[2] : b[0] + b[2];
    int y1 = a[1] + a[3] > b[1] + b[3] ? a[1] + a[3] : b[1] + b[3];
    out[0] = a[0] < b[0] ? a[0] : b[0];
    out[1] = a[1] < b[1] ? a[1] : b[1];
    out[2] = x1 - out[0];
    out[3] = y1 - out[1];
}

/* Adds q, merged into the rectangle whose hull with it grows least when that hull holds no
   more pixels than the two apart (this frame's wax and the last's) or the set is full; so
   the wax and the text in a corner stay two small copies, not one that spans the image.
   Rectangles may overlap: copying a pixel twice does no harm. */
void lava_render_rects_add(rect_set *s, const int q[4])
{
    if (q[2] <= 0 || q[3] <= 0)
        return;
    int best = -1;
    long growth = 0;
    for (int i = 0; i < s->n; i++) {
        int u[4];
        rect_hull(u, s->r[i], q);
        long g = (long)u[2] * u[3] - (long)s->r[i][2] * s->r[i][3] - (long)q[2] * q[3];
        if (best < 0 || g < growth) {
            best = i;
            growth = g;
        }
    }
    if (best >= 0 && (growth <= 0 || s->n == LAVA_RENDER_RECTS)) {
        rect_hull(s->r[best], s->r[best], q);
        return;
    }
    memcpy(s->r[s->n++], q, sizeof s->r[0]);
}

void lava_render_rects_all(rect_set *s, int width, int height)
{
    const int all[4] = { 0, 0, width, height };
    s->n = 1;
    memcpy(s->r[0], all, sizeof all);
}

/* Everything the cached view of the lamp depends on: the camera, the lamp, its colours and
   lights, the image size. Written field by field so that no padding is compared. */
void lava_render_view_key(const lava_render *r, const lava_scene *s, int width, int height,
                                 float key[VIEW_KEY_FLOATS])
{
    float *k = key;
    memcpy(k, s->view, sizeof s->view); k += 16;
    memcpy(k, s->projection, sizeof s->projection); k += 16;
    memcpy(k, s->eye, sizeof s->eye); k += 3;
    const lava_rgb *colours[] = { &s->wax, &s->wax_hot, &s->liquid_colour, &s->glass_colour,
                                  &s->base_colour, &s->cap_colour, &s->background, &s->light,
                                  &s->coil_colour };
    for (size_t i = 0; i < sizeof colours / sizeof colours[0]; i++) {
        *k++ = colours[i]->r;
        *k++ = colours[i]->g;
        *k++ = colours[i]->b;
    }
    memcpy(k, s->light_position, sizeof s->light_position); k += 3;
    *k++ = s->light_power;
    *k++ = s->glass_opacity;
    *k++ = s->liquid_opacity;
    *k++ = s->table_y;
    *k++ = s->table_radius;
    *k++ = (float)s->transparent;
    *k++ = s->liquid ? 1.0f : 0.0f;
    *k++ = (float)r->lamp_serial;
    *k++ = (float)width;
    *k++ = (float)height;
    *k++ = (float)r->upside_down;
    *k++ = s->lamp_light ? (float)s->look : (float)LAVA_LOOK_PLAIN;
    *k++ = (float)s->effects_off;
    assert(k == key + VIEW_KEY_FLOATS);
}

/* The byte order of the window system's pixels: OSMesa's buffer is RGBA, X visuals are BGRA
   or BGRX. Mesa stores an unsized GL_RGBA texture in the order its pixels are handed in, and
   copies between framebuffers of one order are plain memory copies, while any other copy
   is a full-screen draw (0.45 ms at 320x480 on llvmpipe against 0.02). */
#ifdef LAVA_GL_OSMESA
#define WINDOW_PIXEL_ORDER GL_RGBA
#else
#define WINDOW_PIXEL_ORDER GL_BGRA
#endif

static GLuint colour_texture(int width, int height)
{
    GLuint t = 0;
    glGenTextures(1, &t);
    glBindTexture(GL_TEXTURE_2D, t);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGBA, width, height, 0, WINDOW_PIXEL_ORDER,
                 GL_UNSIGNED_BYTE, NULL);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    glBindTexture(GL_TEXTURE_2D, 0);
    return t;
}

/* An 8-bit RGBA colour texture and a depth-stencil renderbuffer (depth: made here when 0,
   else shared) as a framebuffer. */
static int framebuffer_make(GLuint *fbo, GLuint *colour, GLuint *depth, int width, int height,
                            char *err, size_t err_size)
{
    glGenFramebuffers(1, fbo);
    *colour = colour_texture(width, height);
    if (!*depth) {
        glGenRenderbuffers(1, depth);
        glBindRenderbuffer(GL_RENDERBUFFER, *depth);
        glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH24_STENCIL8, width, height);
        glBindRenderbuffer(GL_RENDERBUFFER, 0);
    }
    glBindFramebuffer(GL_FRAMEBUFFER, *fbo);
    glFramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, *colour, 0);
    glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_STENCIL_ATTACHMENT, GL_RENDERBUFFER,
                              *depth);
    GLenum status = glCheckFramebufferStatus(GL_FRAMEBUFFER);
    if (status != GL_FRAMEBUFFER_COMPLETE) {
        lava_fail(err, err_size, "cannot make a %dx%d framebuffer (status 0x%04x, GL error "
                  "0x%04x)", width, height, (unsigned)status, (unsigned)glGetError());
        return -1;
    }
    return 0;
}

/* (Re)allocates the framebuffers when the image size changes: the lamp, the work image and
   the near and far sides of the glass (drawn with the lamp's depth and stencil). */
int lava_render_cache_size(lava_render *r, int width, int height, char *err, size_t err_size)
{
    view_cache *c = &r->cache;
    if (c->lamp.fbo && c->width == width && c->height == height)
        return 0;
    lava_render_cache_free(c);
    c->valid = 0;
    GLint most = 0;
    glGetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &most);
    if (width > most || height > most) {
        lava_fail(err, err_size, "a %dx%d image is larger than this GL's largest framebuffer "
                  "(%d pixels a side)", width, height, (int)most);
        return -1;
    }
    if (framebuffer_make(&c->lamp.fbo, &c->lamp.colour, &c->lamp.depth, width, height, err,
                         err_size) != 0 ||
        framebuffer_make(&c->work.fbo, &c->work.colour, &c->work.depth, width, height, err,
                         err_size) != 0 ||
        framebuffer_make(&c->glass_fbo, &c->glass, &c->lamp.depth, width, height, err,
                         err_size) != 0 ||
        framebuffer_make(&c->far_fbo, &c->far_glass, &c->lamp.depth, width, height, err,
                         err_size) != 0) {
        lava_render_cache_free(c);
        return -1;
    }
    c->width = width;
    c->height = height;
    return 0;
}
