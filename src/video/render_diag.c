/* The renderer's diagnostics: a backend's points, lines and boxes as round points and
   lines, streamed from a staging array that only grows. */
#include "render_internal.h"

#include <stdlib.h>

void lava_render_diag_init(lava_render *r)
{
    lava_render_coloured_vertices(&r->diag_vao, &r->diag_vbo);
}

void lava_render_coloured_vertices(GLuint *vao, GLuint *vbo)
{
    glGenVertexArrays(1, vao);
    glGenBuffers(1, vbo);
    glBindVertexArray(*vao);
    glBindBuffer(GL_ARRAY_BUFFER, *vbo);
    GLsizei stride = DIAG_FLOATS * sizeof(float);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, (const void *)0);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, (const void *)(3 * sizeof(float)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, stride, (const void *)(6 * sizeof(float)));
    glBindVertexArray(0);
}

static float *diag_vertex(float *p, const float pos[3], const float rgb[3], float size)
{
    p[0] = pos[0]; p[1] = pos[1]; p[2] = pos[2];
    p[3] = rgb[0]; p[4] = rgb[1]; p[5] = rgb[2];
    p[6] = size;
    return p + DIAG_FLOATS;
}

/* Fills the staging array: points first, then line vertices (lines and box edges). */
static int build_diagnostics(lava_render *r, const lava_scene *s, size_t *points,
                             size_t *line_vertices)
{
    size_t np = s->points ? s->point_count : 0;
    size_t nl = s->lines ? s->line_count : 0;
    size_t nb = s->boxes ? s->box_count : 0;
    if (np > DIAG_MAX_VERTICES)
        np = DIAG_MAX_VERTICES;
    if (nl > (DIAG_MAX_VERTICES - np) / 2)
        nl = (DIAG_MAX_VERTICES - np) / 2;
    if (nb > (DIAG_MAX_VERTICES - np - 2 * nl) / 24)
        nb = (DIAG_MAX_VERTICES - np - 2 * nl) / 24;
    size_t total = np + 2 * nl + 24 * nb;
    if (total > r->diag_data_cap) {
        size_t cap = r->diag_data_cap ? r->diag_data_cap : 1024;
        while (cap < total)
            cap *= 2;
        float *d = realloc(r->diag_data, cap * DIAG_FLOATS * sizeof(float));
        if (!d)
            return -1;
        r->diag_data = d;
        r->diag_data_cap = cap;
    }
    float *p = r->diag_data;
    for (size_t i = 0; i < np; i++)
        p = diag_vertex(p, s->points[i].position, s->points[i].rgb, s->points[i].size);
    for (size_t i = 0; i < nl; i++) {
        p = diag_vertex(p, s->lines[i].a, s->lines[i].rgb, 0.0f);
        p = diag_vertex(p, s->lines[i].b, s->lines[i].rgb, 0.0f);
    }
    for (size_t i = 0; i < nb; i++) {
        const lava_diag_box *b = &s->boxes[i];
        float c[8][3];
        for (int k = 0; k < 8; k++) {
            c[k][0] = (k & 1) ? b->max[0] : b->min[0];
            c[k][1] = (k & 2) ? b->max[1] : b->min[1];
            c[k][2] = (k & 4) ? b->max[2] : b->min[2];
        }
        /* The 12 edges join corners that differ in one coordinate. */
        for (int k = 0; k < 8; k++)
            for (int bit = 1; bit < 8; bit <<= 1)
                if (!(k & bit)) {
                    p = diag_vertex(p, c[k], b->rgb, 0.0f);
                    p = diag_vertex(p, c[k | bit], b->rgb, 0.0f);
                }
    }
    *points = np;
    *line_vertices = 2 * nl + 24 * nb;
    return 0;
}

void lava_render_draw_diagnostics(lava_render *r, const lava_scene *s, int height)
{
    size_t np = 0, nlv = 0;
    if (build_diagnostics(r, s, &np, &nlv) != 0 || np + nlv == 0)
        return;
    glUseProgram(r->diag);
    glUniformMatrix4fv(r->du.view, 1, GL_FALSE, s->view);
    glUniformMatrix4fv(r->du.proj, 1, GL_FALSE, r->projection);
    glUniform1f(r->du.scale, s->projection[5] * 0.5f * (float)height);
    glBindVertexArray(r->diag_vao);
    glBindBuffer(GL_ARRAY_BUFFER, r->diag_vbo);
    lava_render_stream(GL_ARRAY_BUFFER, &r->diag_cap,
                       (GLsizeiptr)((np + nlv) * DIAG_FLOATS * sizeof(float)), r->diag_data);
    glEnable(GL_PROGRAM_POINT_SIZE);
    if (np) {
        glUniform1i(r->du.round, 1);
        glDrawArrays(GL_POINTS, 0, (GLsizei)np);
    }
    if (nlv) {
        glUniform1i(r->du.round, 0);
        glDrawArrays(GL_LINES, (GLint)np, (GLsizei)nlv);
    }
    glDisable(GL_PROGRAM_POINT_SIZE);
}
