/* The shared GL 3.3 renderer: one lit shader with a mode per material, VAOs per lamp part
   (uploaded on theme change), the lamp drawn once per view into a framebuffer of its own, a
   streamed wax buffer, diagnostics as points/lines, bitmap text (render_*.c). This file:
   creating and freeing it. */
#include "render_internal.h"
#include "lavalamp/error.h"

#include <stdio.h>
#include <stdlib.h>

/* ---- Creation ------------------------------------------------------------------------------- */

static int check_version(char *err, size_t err_size, char *info, size_t info_size)
{
    const char *version = (const char *)glGetString(GL_VERSION);
    const char *renderer = (const char *)glGetString(GL_RENDERER);
    if (!version) {
        lava_fail(err, err_size, "no current OpenGL context (glGetString(GL_VERSION) is NULL)");
        return -1;
    }
    snprintf(info, info_size, "%s / %s", version, renderer ? renderer : "unknown renderer");
    int major = 0, minor = 0;
    const char *p = version;
    while (*p && (*p < '0' || *p > '9'))  /* "OpenGL ES 3.2" style prefixes */
        p++;
    if (sscanf(p, "%d.%d", &major, &minor) != 2 || major < 3 || (major == 3 && minor < 3)) {
        lava_fail(err, err_size, "OpenGL 3.3 is needed, but this context offers %s", info);
        return -1;
    }
    return 0;
}

lava_render *lava_render_create(char *err, size_t err_size)
{
    lava_render *r = calloc(1, sizeof *r);
    if (!r) {
        lava_fail(err, err_size, "out of memory for the renderer");
        return NULL;
    }
    if (check_version(err, err_size, r->info, sizeof r->info) != 0) {
        free(r);
        return NULL;
    }
    while (glGetError() != GL_NO_ERROR) /* loaders (GLEW in a core context) leave some */
        ;
    if (lava_render_programs(r, err, err_size) != 0) {
        lava_render_destroy(r);
        return NULL;
    }

    render_mesh *meshes[6] = { &r->base, &r->cap, &r->glass, &r->table, &r->wax, &r->coil };
    for (int i = 0; i < 6; i++)
        lava_render_mesh_init(meshes[i]);
    lava_render_build_table(&r->table);
    lava_render_diag_init(r);
    lava_render_light_init(r);
    lava_render_font_init(r);
    if (lava_render_bloom_init(r, err, err_size) != 0) {
        lava_render_destroy(r);
        return NULL;
    }

    GLenum e = glGetError();
    if (e != GL_NO_ERROR) {
        lava_fail(err, err_size, "GL error 0x%04x while setting up the renderer on %s",
                  (unsigned)e, r->info);
        lava_render_destroy(r);
        return NULL;
    }
    return r;
}

int lava_render_read_rgb(lava_render *r, unsigned char *rgb, int width, int height)
{
    const view_cache *c = r ? &r->cache : NULL;
    if (!c || !rgb || !c->valid || width != c->width || height != c->height)
        return -1;
    while (glGetError() != GL_NO_ERROR)
        ;
    GLint read = 0;
    glGetIntegerv(GL_READ_FRAMEBUFFER_BINDING, &read);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, c->work.fbo);
    glReadBuffer(GL_COLOR_ATTACHMENT0);
    glPixelStorei(GL_PACK_ALIGNMENT, 1);
    glReadPixels(0, 0, width, height, GL_RGB, GL_UNSIGNED_BYTE, rgb);
    glBindFramebuffer(GL_READ_FRAMEBUFFER, (GLuint)read);
    if (glGetError() != GL_NO_ERROR)
        return -1;
    /* GL hands rows out bottom first: the image's top first only if it was upside down. */
    if (!r->upside_down) {
        size_t stride = (size_t)width * 3;
        for (int y = 0; y < height / 2; y++) {
            unsigned char *a = rgb + (size_t)y * stride;
            unsigned char *b = rgb + (size_t)(height - 1 - y) * stride;
            for (size_t i = 0; i < stride; i++) {
                unsigned char t = a[i];
                a[i] = b[i];
                b[i] = t;
            }
        }
    }
    return 0;
}

const char *lava_render_gl_info(const lava_render *r)
{
    return r ? r->info : "";
}

void lava_render_destroy(lava_render *r)
{
    if (!r)
        return;
    render_mesh *meshes[6] = { &r->base, &r->cap, &r->glass, &r->table, &r->wax, &r->coil };
    for (int i = 0; i < 6; i++)
        lava_render_mesh_free(meshes[i]);
    if (r->diag_vao)
        glDeleteVertexArrays(1, &r->diag_vao);
    if (r->diag_vbo)
        glDeleteBuffers(1, &r->diag_vbo);
    if (r->text_vao)
        glDeleteVertexArrays(1, &r->text_vao);
    if (r->text_vbo)
        glDeleteBuffers(1, &r->text_vbo);
    if (r->font_tex)
        glDeleteTextures(1, &r->font_tex);
    for (int m = 0; m < MODE_COUNT; m++)
        if (r->lit[m].id)
            glDeleteProgram(r->lit[m].id);
    if (r->diag)
        glDeleteProgram(r->diag);
    if (r->text)
        glDeleteProgram(r->text);
    if (r->layer)
        glDeleteProgram(r->layer);
    lava_render_light_free(r);
    lava_render_bloom_free(r);
    if (r->light_tex)
        glDeleteTextures(1, &r->light_tex);
    if (r->layer_vao)
        glDeleteVertexArrays(1, &r->layer_vao);
    lava_render_cache_free(&r->cache);
    free(r->diag_data);
    free(r);
}
