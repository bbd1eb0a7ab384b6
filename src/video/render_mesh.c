/* The renderer's meshes: VAOs laid out as lava_vertex, static lamp parts uploaded on a new
   lamp, streamed wax, the table's disc. */
#include "render_internal.h"
#include "lavalamp/error.h"

#include <math.h>
#include <string.h>

void lava_render_mesh_init(render_mesh *m)
{
    glGenVertexArrays(1, &m->vao);
    glGenBuffers(1, &m->vbo);
    glGenBuffers(1, &m->ibo);
    glBindVertexArray(m->vao);
    glBindBuffer(GL_ARRAY_BUFFER, m->vbo);
    glBindBuffer(GL_ELEMENT_ARRAY_BUFFER, m->ibo);
    GLsizei stride = (GLsizei)sizeof(lava_vertex);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride,
                          (const void *)offsetof(lava_vertex, position));
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride,
                          (const void *)offsetof(lava_vertex, normal));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, stride,
                          (const void *)offsetof(lava_vertex, temperature));
    glBindVertexArray(0);
}

void lava_render_mesh_free(render_mesh *m)
{
    if (m->vao)
        glDeleteVertexArrays(1, &m->vao);
    if (m->vbo)
        glDeleteBuffers(1, &m->vbo);
    if (m->ibo)
        glDeleteBuffers(1, &m->ibo);
    memset(m, 0, sizeof *m);
}

/* Rejects what would make GL read outside the arrays. */
int lava_render_geometry_ok(const lava_geometry *g, const char *name, char *err, size_t err_size)
{
    if (!g || g->index_count == 0)
        return 1;
    if (!g->vertices || !g->indices || g->index_count % 3 != 0) {
        lava_fail(err, err_size, "%s geometry is malformed (%u indices)", name,
                  (unsigned)g->index_count);
        return 0;
    }
    uint32_t worst = 0;
    for (uint32_t i = 0; i < g->index_count; i++)   /* written so that it vectorises */
        worst = g->indices[i] > worst ? g->indices[i] : worst;
    if (worst >= g->vertex_count) {
        lava_fail(err, err_size, "%s geometry refers to vertex %u of %u", name,
                  (unsigned)worst, (unsigned)g->vertex_count);
        return 0;
    }
    return 1;
}

static void upload_static(render_mesh *m, const lava_geometry *g)
{
    glBindVertexArray(m->vao);
    glBindBuffer(GL_ARRAY_BUFFER, m->vbo);
    if (!g || g->index_count == 0) {
        m->index_count = 0;
        glBindVertexArray(0);
        return;
    }
    glBufferData(GL_ARRAY_BUFFER, (GLsizeiptr)(g->vertex_count * sizeof(lava_vertex)),
                 g->vertices, GL_STATIC_DRAW);
    glBufferData(GL_ELEMENT_ARRAY_BUFFER, (GLsizeiptr)(g->index_count * sizeof(uint32_t)),
                 g->indices, GL_STATIC_DRAW);
    m->index_count = (GLsizei)g->index_count;
    glBindVertexArray(0);
}

/* Refills a streamed buffer; its storage only ever grows. Not orphaned each frame: llvmpipe
   zero-fills every new buffer (0.17 ms a frame for the wax at 600x900), and it has read the
   vertices by the time a draw call returns, so refilling in place never waits. */
void lava_render_stream(GLenum target, GLsizeiptr *cap, GLsizeiptr size, const void *data)
{
    if (size > *cap) {
        GLsizeiptr c = *cap ? *cap : 65536;
        while (c < size)
            c *= 2;
        *cap = c;
        glBufferData(target, *cap, NULL, GL_STREAM_DRAW);
    }
    glBufferSubData(target, 0, size, data);
}

void lava_render_upload_stream(render_mesh *m, const lava_geometry *g)
{
    glBindVertexArray(m->vao);
    glBindBuffer(GL_ARRAY_BUFFER, m->vbo);
    lava_render_stream(GL_ARRAY_BUFFER, &m->vbo_cap,
                       (GLsizeiptr)(g->vertex_count * sizeof(lava_vertex)), g->vertices);
    lava_render_stream(GL_ELEMENT_ARRAY_BUFFER, &m->ibo_cap,
                       (GLsizeiptr)(g->index_count * sizeof(uint32_t)), g->indices);
    m->index_count = (GLsizei)g->index_count;
    glBindVertexArray(0);
}

void lava_render_mesh_draw(const render_mesh *m)
{
    if (m->index_count <= 0)
        return;
    glBindVertexArray(m->vao);
    glDrawElements(GL_TRIANGLES, m->index_count, GL_UNSIGNED_INT, NULL);
}

/* A unit disc facing up; the table's model matrix scales and lifts it. */
void lava_render_build_table(render_mesh *m)
{
    lava_vertex v[TABLE_SEGMENTS + 1];
    uint32_t idx[TABLE_SEGMENTS * 3];
    memset(v, 0, sizeof v);
    v[0].normal[1] = 1.0f;
    for (int j = 0; j < TABLE_SEGMENTS; j++) {
        double a = 2.0 * 3.14159265358979 * j / TABLE_SEGMENTS;
        v[j + 1].position[0] = (float)sin(a);
        v[j + 1].position[2] = (float)cos(a);
        v[j + 1].normal[1] = 1.0f;
        idx[j * 3] = 0;
        idx[j * 3 + 1] = (uint32_t)(j + 1);
        idx[j * 3 + 2] = (uint32_t)((j + 1) % TABLE_SEGMENTS + 1);
    }
    lava_geometry g = { v, TABLE_SEGMENTS + 1, TABLE_SEGMENTS + 1, idx, TABLE_SEGMENTS * 3,
                        TABLE_SEGMENTS * 3 };
    upload_static(m, &g);
}

/* Bottle height (top of the liquid), glass thickness (widest glass minus widest liquid: the
   lathe offsets the glass uniformly) and lamp radius, from the uploaded geometry. */
static float max_radius(const lava_geometry *g, float *max_y)
{
    float rad = 0.0f;
    if (!g || !g->vertices)
        return 0.0f;
    for (uint32_t i = 0; i < g->vertex_count; i++) {
        const float *q = g->vertices[i].position;
        if (max_y && q[1] > *max_y)
            *max_y = q[1];
        float d = sqrtf(q[0] * q[0] + q[2] * q[2]);
        if (d > rad)
            rad = d;
    }
    return rad;
}

static void lamp_extent(lava_render *r, const lava_scene *s)
{
    float h = 0.0f;
    float liquid = max_radius(s->liquid, &h);
    float glass = max_radius(s->glass, NULL);
    float base = max_radius(s->base, NULL);
    r->glass_height = h > 0.0f ? h : 1.0f;
    r->glass_thickness = liquid > 0.0f && glass > liquid ? glass - liquid : 0.0f;
    float rad = glass > base ? glass : base;
    r->lamp_radius = rad > 0.0f ? rad : 1.0f;
    r->glass_radius = glass > 0.0f ? glass : r->lamp_radius;
}

int lava_render_upload_lamp(lava_render *r, const lava_scene *s, char *err, size_t err_size)
{
    if (!lava_render_geometry_ok(s->base, "base", err, err_size) ||
        !lava_render_geometry_ok(s->cap, "cap", err, err_size) ||
        !lava_render_geometry_ok(s->glass, "glass", err, err_size) ||
        !lava_render_geometry_ok(s->liquid, "liquid", err, err_size) ||
        !lava_render_geometry_ok(s->coil, "coil", err, err_size))
        return -1;
    upload_static(&r->base, s->base);
    upload_static(&r->coil, s->coil);
    upload_static(&r->cap, s->cap);
    upload_static(&r->glass, s->glass);
    lamp_extent(r, s);
    r->have_lamp = 1;
    r->lamp_serial = s->lamp_serial;
    return 0;
}
