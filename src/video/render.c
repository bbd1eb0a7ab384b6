/* The shared GL 3.3 renderer: one lit shader with a mode per material, VAOs per lamp part
   (uploaded on theme change), the lamp drawn once per view into a framebuffer of its own, a
   streamed wax buffer, diagnostics as points/lines, bitmap text. */
#include "render.h"
#include "gl.h"
#include "lavalamp/error.h"

#include <assert.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define TEXT_MAX_CHARS 256
#define DIAG_MAX_VERTICES (1u << 22)   /* 4M: beyond this diagnostics are cut, not grown */
#define DIAG_FLOATS 7                  /* position, rgb, size */
#define TABLE_SEGMENTS 96

enum { MODE_TABLE = 0, MODE_METAL = 1, MODE_WAX = 2, MODE_BOTTLE_FAR = 3, MODE_BOTTLE_NEAR = 4,
       MODE_WAX_VERTEX = 5, MODE_COUNT };

static const char *const mode_names[MODE_COUNT] = { "table", "metal", "wax", "far bottle",
                                                    "near bottle", "wax lit per vertex" };

/* One material's program and its uniforms (-1 for those its MODE does not use). */
typedef struct lit_program {
    GLuint id;
    GLint view, proj, model, eye, key, fill, colour, colour2, light, bulb, background, power,
          alpha, table_radius, glass_h, atten, thickness, liquid_alpha;
} lit_program;

/* A framebuffer of the image's size: 8-bit RGBA colour (a texture), depth with stencil. */
typedef struct render_target {
    GLuint fbo, colour, depth;
} render_target;

#define VIEW_KEY_FLOATS 73

/* A few rectangles (x, y, w, h) of the image: see rects_add. */
typedef struct rect_set {
    int n;
    int r[LAVA_RENDER_RECTS][4];
} rect_set;

/* The lamp without wax as the camera sees it (colour and depth), kept while the view does not
   change; and the framebuffer each frame is composed in. */
typedef struct view_cache {
    render_target lamp, work;
    GLuint glass_fbo, glass;      /* the near side of the bottle alone: see draw_wax */
    int width, height;
    int valid;
    float key[VIEW_KEY_FLOATS];   /* what the lamp image was drawn for (view_key) */
    rect_set dirty;               /* where the work image differs from the lamp */
} view_cache;

typedef struct render_mesh {
    GLuint vao, vbo, ibo;
    GLsizeiptr vbo_cap, ibo_cap;  /* streamed meshes only */
    GLsizei index_count;
} render_mesh;

struct lava_render {
    lit_program lit[MODE_COUNT];
    GLuint diag, text;
    struct { GLint view, proj, scale, round; } du;
    struct { GLint viewport, offset, colour, font, up; } tu;

    render_mesh base, cap, glass, table, wax;
    int have_lamp;
    unsigned lamp_serial;
    float glass_height, glass_thickness, lamp_radius;

    GLuint diag_vao, diag_vbo;
    GLsizeiptr diag_cap;
    float *diag_data;             /* staging, grows only */
    size_t diag_data_cap;         /* in vertices */

    view_cache cache;
    int keep_target;              /* framebuffer 0 keeps what is copied into it */
    int target_synced;            /* ... and holds the work image as it is now */
    int target_w, target_h;
    rect_set changed;             /* what the last call changed in its framebuffer */
    float projection[16];         /* this frame's, turned when upside_down */
    int upside_down;              /* the frame is composed upside down: see lava_render_draw */

    GLuint text_vao, text_vbo, font_tex;
    GLuint layer, layer_vao;      /* draws a cached layer over the scissor box */
    GLint layer_tex;
    float text_data[TEXT_MAX_CHARS * 6 * 4];

    char info[256];
};

/* ---- Shaders ------------------------------------------------------------------------------ */

/* Put before both stages of every material (after #version and MODE): the uniforms, and the
   wax's lighting, which the wax runs per pixel (MODE_WAX) or per vertex (MODE_WAX_VERTEX).
   u_light is the bulb colour times its power; u_key/u_fill are world directions to lights
   fixed relative to the viewer (key upper left, fill right). */
static const char *lit_common =
    "uniform mat4 u_view, u_proj, u_model;\n"
    "uniform vec3 u_eye, u_key, u_fill, u_colour, u_colour2, u_light, u_bulb, u_background;\n"
    "uniform float u_power, u_alpha, u_table_radius, u_glass_h, u_atten, u_thickness;\n"
    "uniform float u_liquid_alpha;\n"
    /* wax at p (unit normal n, unit direction v to the eye): lit from the bulb below with
       wrapped diffuse (wax scatters), light through thin edges, a faint glow of its own when
       hot */
    "vec3 wax_colour(vec3 n, vec3 v, vec3 p, float temp) {\n"
    "    float ndv = max(dot(n, v), 0.0);\n"
    "    float t = clamp(temp, 0.0, 1.0);\n"
    "    vec3 base = mix(u_colour, u_colour2, t);\n"
    "    vec3 tb = u_bulb - p;\n"
    "    float d = length(tb);\n"
    "    vec3 l = tb / max(d, 1e-4);\n"
    "    float wrap = max((dot(n, l) + 0.5) / 1.5, 0.0);\n"
    "    float att = 1.0 / (1.0 + (d / u_atten) * (d / u_atten));\n"
    "    float key = max(dot(n, u_key), 0.0) * 0.3 + max(dot(n, u_fill), 0.0) * 0.12;\n"
    "    float rim = (1.0 - ndv) * (1.0 - ndv);\n"
    "    vec3 c = base * (0.14 + key);\n"
    "    c += base * u_light * (1.8 * wrap * att + 0.5 * rim * att);\n"
    "    c += u_colour2 * t * 0.2 * u_power;\n"
    "    float s2 = max(dot(n, normalize(u_key + v)), 0.0); s2 *= s2;\n"
    "    float s8 = s2 * s2; s8 *= s8;\n"
    "    return c + vec3(s8 * s8 * s8 * s2 * s2 * s2 * 0.2);   /* ^30 by squaring: pow is slow */\n"
    "}\n";

static const char *lit_vs =
    "layout(location = 0) in vec3 a_pos;\n"
    "layout(location = 1) in vec3 a_normal;\n"
    "layout(location = 2) in float a_temp;\n"
    "out vec4 v_pos_temp;\n"
    "out vec3 v_normal;\n"
    "#if MODE == 5\n"
    "out vec3 v_colour;\n"
    "#endif\n"
    "void main() {\n"
    "    vec4 w = u_model * vec4(a_pos, 1.0);\n"
    "    v_pos_temp = vec4(w.xyz, a_temp);\n"
    "    v_normal = mat3(u_model) * a_normal;\n"
    "    gl_Position = u_proj * u_view * w;\n"
    "#if MODE == 5\n"
    /*   the wax's back faces are culled: no side to choose */
    "    v_colour = wax_colour(normalize(v_normal), normalize(u_eye - w.xyz), w.xyz, a_temp);\n"
    "#endif\n"
    "}\n";

/* One source compiled once per material with MODE defined (a branch on a uniform would make
   llvmpipe run every material's code for every pixel); see render.h for how the translucent
   parts compose. */
static const char *lit_fs =
    "in vec4 v_pos_temp;\n"
    "in vec3 v_normal;\n"
    "#if MODE == 5\n"
    "in vec3 v_colour;\n"
    "#endif\n"
    "out vec4 o_colour;\n"
    "void main() {\n"
    "#if MODE == 5\n"
    "    o_colour = vec4(v_colour, 1.0);\n"
    "#else\n"
    "    vec3 v_pos = v_pos_temp.xyz;\n"
    "    float v_temp = v_pos_temp.w;\n"
    "    vec3 n = normalize(v_normal);\n"
    "    if (!gl_FrontFacing) n = -n;\n"
    "    vec3 v = normalize(u_eye - v_pos);\n"
    "    float ndv = max(dot(n, v), 0.0);\n"
    "#if MODE == 0\n"
    /*       table: dark surface, a pool of the lamp's light, fading into the background */
    "        float d = length(v_pos.xz);\n"
    "        vec3 c = u_colour * (0.75 + 0.25 * max(u_key.y, 0.0));\n"
    "        c += u_colour2 * exp(-d * d / (2.0 * u_atten * u_atten));\n"
    "        float f = smoothstep(0.5 * u_table_radius, u_table_radius, d);\n"
    "        o_colour = vec4(mix(c, u_background, f), 1.0);\n"
    "#elif MODE == 1\n"
    /*       base and cap: brushed metal, sky-and-floor reflection, specular */
    "        vec3 h = normalize(u_key + v);\n"
    "        float diff = max(dot(n, u_key), 0.0);\n"
    "        float fill = max(dot(n, u_fill), 0.0);\n"
    "        float env = 0.5 + 0.5 * reflect(-v, n).y;\n"
    "        float spec = pow(max(dot(n, h), 0.0), 40.0);\n"
    "        float rim = pow(1.0 - ndv, 4.0);\n"
    "        vec3 c = u_colour * (0.18 + 0.62 * diff + 0.22 * fill + 0.25 * env + 0.25 * rim);\n"
    "        c += mix(vec3(1.0), u_colour, 0.3) * spec * 0.6;\n"
    "        c += u_light * v_temp * 1.2;\n"
    "        o_colour = vec4(c, 1.0);\n"
    "#elif MODE == 2\n"
    "        o_colour = vec4(wax_colour(n, v, v_pos, v_temp), 1.0);\n"
    "#else\n"
    /*       the bottle, MODE 3 its far wall, MODE 4 its near wall: glass (thin tint face-on,
             more opaque and bright towards the outline, a sharp key highlight on the near
             side) composed with the liquid beside it, when the line of sight crosses the
             liquid at all (not in the band of bare glass at the outline). One pass per side
             instead of separate glass and liquid passes halves the blending work. */
    "        float fr = 1.0 - ndv;\n"
    "        float fres = fr * fr * fr;\n"
    "        float ag = u_alpha + (1.0 - u_alpha) * 0.6 * fres;\n"
    "        vec3 glass = u_colour * ag + vec3(0.25) * fres;\n"
    "#if MODE == 4\n"
    "        float hs = max(dot(n, normalize(u_key + v)), 0.0);\n"
    "        float h16 = hs * hs; h16 *= h16; h16 *= h16; h16 *= h16;\n"
    "        float h64 = h16 * h16; h64 *= h64;\n"
    "        glass += vec3(h64 * h16 * 0.9);   /* hs^80 by squaring: pow is slow on llvmpipe */\n"
    "#endif\n"
    /*       closest approach of the sight line to the axis, against the inner radius here */
    "        vec2 sxz = v.xz;\n"
    "        float sl = length(sxz);\n"
    "        float closest = sl > 1e-5 ? abs(v_pos.x * sxz.y - v_pos.z * sxz.x) / sl : 0.0;\n"
    "        float inner = length(v_pos.xz) - u_thickness;\n"
    "        float la = (closest < inner || abs(n.y) > 0.99) ? u_liquid_alpha : 0.0;\n"
    "        float y = clamp(v_pos.y / max(u_glass_h, 1e-3), 0.0, 1.0);\n"
    "        vec3 liquid = u_colour2 * (0.9 + 0.8 * u_power * exp(-2.5 * y)) * la;\n"
    "        float a = 1.0 - (1.0 - ag) * (1.0 - la);\n"
    "#if MODE == 3\n"
    "        o_colour = vec4(glass * (1.0 - la) + liquid, a);\n"
    "#else\n"
    "        o_colour = vec4(liquid * (1.0 - ag) + glass, a);\n"
    "#endif\n"
    "#endif\n"
    "#endif\n"
    "}\n";

static const char *diag_vs =
    "#version 330 core\n"
    "layout(location = 0) in vec3 a_pos;\n"
    "layout(location = 1) in vec3 a_rgb;\n"
    "layout(location = 2) in float a_size;\n"
    "uniform mat4 u_view, u_proj;\n"
    "uniform float u_scale;\n"
    "out vec3 v_rgb;\n"
    "void main() {\n"
    "    vec4 c = u_proj * u_view * vec4(a_pos, 1.0);\n"
    "    gl_Position = c;\n"
    /*   size is a diameter in cm: perspective makes it pixels */
    "    gl_PointSize = clamp(a_size * u_scale / max(c.w, 1e-3), 2.0, 64.0);\n"
    "    v_rgb = a_rgb;\n"
    "}\n";

static const char *diag_fs =
    "#version 330 core\n"
    "in vec3 v_rgb;\n"
    "out vec4 o_colour;\n"
    "uniform int u_round;\n"
    "void main() {\n"
    "    vec3 c = v_rgb;\n"
    "    if (u_round == 1) {\n"
    "        vec2 q = gl_PointCoord * 2.0 - 1.0;\n"
    "        float rr = dot(q, q);\n"
    "        if (rr > 1.0) discard;\n"
    "        c *= 0.6 + 0.4 * sqrt(1.0 - rr);\n"
    "    }\n"
    "    o_colour = vec4(c, 1.0);\n"
    "}\n";

static const char *text_vs =
    "#version 330 core\n"
    "layout(location = 0) in vec2 a_pos;\n"
    "layout(location = 1) in vec2 a_uv;\n"
    "uniform vec2 u_viewport, u_offset;\n"
    "uniform float u_up;\n"
    "out vec2 v_uv;\n"
    "void main() {\n"
    "    vec2 p = a_pos + u_offset;\n"
    /*   pixels from the top left; u_up is -1 when the frame is composed upside down */
    "    gl_Position = vec4(p.x / u_viewport.x * 2.0 - 1.0,"
    " u_up * (1.0 - p.y / u_viewport.y * 2.0),"
    " 0.0, 1.0);\n"
    "    v_uv = a_uv;\n"
    "}\n";

/* One triangle over the whole image (the scissor box cuts it), each pixel the texel under
   it: a layer cached at the image's size, composed as it was drawn. */
static const char *layer_vs =
    "#version 330 core\n"
    "void main() {\n"
    "    gl_Position = vec4(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0,"
    " 0.0, 1.0);\n"
    "}\n";

static const char *layer_fs =
    "#version 330 core\n"
    "uniform sampler2D u_layer;\n"
    "out vec4 o_colour;\n"
    "void main() {\n"
    "    o_colour = texelFetch(u_layer, ivec2(gl_FragCoord.xy), 0);\n"
    "}\n";

static const char *text_fs =
    "#version 330 core\n"
    "in vec2 v_uv;\n"
    "out vec4 o_colour;\n"
    "uniform sampler2D u_font;\n"
    "uniform vec3 u_colour;\n"
    "void main() {\n"
    "    if (texture(u_font, v_uv).r < 0.5) discard;\n"
    "    o_colour = vec4(u_colour, 1.0);\n"
    "}\n";

/* Compiles prefix + src (the prefix carries #version and defines; may be NULL). */
static GLuint compile(GLenum type, const char *prefix, const char *src, const char *name,
                      char *err, size_t err_size)
{
    GLuint s = glCreateShader(type);
    if (!s) {
        lava_fail(err, err_size, "glCreateShader failed for the %s shader", name);
        return 0;
    }
    const char *parts[2] = { prefix ? prefix : "", src };
    glShaderSource(s, 2, parts, NULL);
    glCompileShader(s);
    GLint ok = 0;
    glGetShaderiv(s, GL_COMPILE_STATUS, &ok);
    if (!ok) {
        char log[1024] = "";
        glGetShaderInfoLog(s, sizeof log, NULL, log);
        lava_fail(err, err_size, "the %s %s shader does not compile: %s", name,
                  type == GL_VERTEX_SHADER ? "vertex" : "fragment", log);
        glDeleteShader(s);
        return 0;
    }
    return s;
}

static GLuint program(const char *prefix, const char *vs_src, const char *fs_src,
                      const char *name, char *err, size_t err_size)
{
    GLuint vs = compile(GL_VERTEX_SHADER, prefix, vs_src, name, err, err_size);
    if (!vs)
        return 0;
    GLuint fs = compile(GL_FRAGMENT_SHADER, prefix, fs_src, name, err, err_size);
    if (!fs) {
        glDeleteShader(vs);
        return 0;
    }
    GLuint p = glCreateProgram();
    glAttachShader(p, vs);
    glAttachShader(p, fs);
    glLinkProgram(p);
    glDeleteShader(vs);
    glDeleteShader(fs);
    GLint ok = 0;
    glGetProgramiv(p, GL_LINK_STATUS, &ok);
    if (!ok) {
        char log[1024] = "";
        glGetProgramInfoLog(p, sizeof log, NULL, log);
        lava_fail(err, err_size, "the %s shader program does not link: %s", name, log);
        glDeleteProgram(p);
        return 0;
    }
    return p;
}

/* ---- Meshes -------------------------------------------------------------------------------- */

static void mesh_init(render_mesh *m)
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

static void mesh_free(render_mesh *m)
{
    if (m->vao)
        glDeleteVertexArrays(1, &m->vao);
    if (m->vbo)
        glDeleteBuffers(1, &m->vbo);
    if (m->ibo)
        glDeleteBuffers(1, &m->ibo);
    memset(m, 0, sizeof *m);
}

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

static void view_cache_free(view_cache *c)
{
    framebuffer_free(&c->lamp);
    framebuffer_free(&c->work);
    if (c->glass_fbo)
        glDeleteFramebuffers(1, &c->glass_fbo);
    if (c->glass)
        glDeleteTextures(1, &c->glass);
    c->glass_fbo = c->glass = 0;
}

/* Rejects what would make GL read outside the arrays. */
static int geometry_ok(const lava_geometry *g, const char *name, char *err, size_t err_size)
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
static void stream(GLenum target, GLsizeiptr *cap, GLsizeiptr size, const void *data)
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

static void upload_stream(render_mesh *m, const lava_geometry *g)
{
    glBindVertexArray(m->vao);
    glBindBuffer(GL_ARRAY_BUFFER, m->vbo);
    stream(GL_ARRAY_BUFFER, &m->vbo_cap, (GLsizeiptr)(g->vertex_count * sizeof(lava_vertex)),
           g->vertices);
    stream(GL_ELEMENT_ARRAY_BUFFER, &m->ibo_cap,
           (GLsizeiptr)(g->index_count * sizeof(uint32_t)), g->indices);
    m->index_count = (GLsizei)g->index_count;
    glBindVertexArray(0);
}

static void mesh_draw(const render_mesh *m)
{
    if (m->index_count <= 0)
        return;
    glBindVertexArray(m->vao);
    glDrawElements(GL_TRIANGLES, m->index_count, GL_UNSIGNED_INT, NULL);
}

/* A unit disc facing up; the table's model matrix scales and lifts it. */
static void build_table(render_mesh *m)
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

/* ---- Font ----------------------------------------------------------------------------------- */

#define FONT_CELL_W (LAVA_FONT_W + 1)
#define FONT_CELL_H (LAVA_FONT_H + 1)
#define FONT_TEX_W (FONT_CELL_W * LAVA_FONT_COUNT)

static void build_font(lava_render *r)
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
    for (int m = 0; m < MODE_COUNT; m++) {
        char prefix[4096];
        if (snprintf(prefix, sizeof prefix, "#version 330 core\n#define MODE %d\n%s", m,
                     lit_common) >= (int)sizeof prefix) {
            lava_fail(err, err_size, "the %s shader's prefix is too long", mode_names[m]);
            lava_render_destroy(r);
            return NULL;
        }
        lit_program *lp = &r->lit[m];
        lp->id = program(prefix, lit_vs, lit_fs, mode_names[m], err, err_size);
        if (!lp->id) {
            lava_render_destroy(r);
            return NULL;
        }
#define LIT(name) lp->name = glGetUniformLocation(lp->id, "u_" #name)
        LIT(view); LIT(proj); LIT(model); LIT(eye); LIT(key); LIT(fill); LIT(colour);
        LIT(colour2); LIT(light); LIT(bulb); LIT(background); LIT(power); LIT(alpha);
        LIT(table_radius); LIT(glass_h); LIT(atten); LIT(thickness); LIT(liquid_alpha);
#undef LIT
    }
    r->diag = program(NULL, diag_vs, diag_fs, "diagnostics", err, err_size);
    r->text = r->diag ? program(NULL, text_vs, text_fs, "text", err, err_size) : 0;
    if (!r->text) {
        lava_render_destroy(r);
        return NULL;
    }
    r->du.view = glGetUniformLocation(r->diag, "u_view");
    r->du.proj = glGetUniformLocation(r->diag, "u_proj");
    r->du.scale = glGetUniformLocation(r->diag, "u_scale");
    r->du.round = glGetUniformLocation(r->diag, "u_round");
    r->tu.viewport = glGetUniformLocation(r->text, "u_viewport");
    r->tu.offset = glGetUniformLocation(r->text, "u_offset");
    r->tu.colour = glGetUniformLocation(r->text, "u_colour");
    r->tu.font = glGetUniformLocation(r->text, "u_font");
    r->tu.up = glGetUniformLocation(r->text, "u_up");
    r->layer = program(NULL, layer_vs, layer_fs, "layer", err, err_size);
    if (!r->layer) {
        lava_render_destroy(r);
        return NULL;
    }
    r->layer_tex = glGetUniformLocation(r->layer, "u_layer");
    glGenVertexArrays(1, &r->layer_vao);

    render_mesh *meshes[5] = { &r->base, &r->cap, &r->glass, &r->table, &r->wax };
    for (int i = 0; i < 5; i++)
        mesh_init(meshes[i]);
    build_table(&r->table);

    glGenVertexArrays(1, &r->diag_vao);
    glGenBuffers(1, &r->diag_vbo);
    glBindVertexArray(r->diag_vao);
    glBindBuffer(GL_ARRAY_BUFFER, r->diag_vbo);
    GLsizei stride = DIAG_FLOATS * sizeof(float);
    glEnableVertexAttribArray(0);
    glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, stride, (const void *)0);
    glEnableVertexAttribArray(1);
    glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, stride, (const void *)(3 * sizeof(float)));
    glEnableVertexAttribArray(2);
    glVertexAttribPointer(2, 1, GL_FLOAT, GL_FALSE, stride, (const void *)(6 * sizeof(float)));
    glBindVertexArray(0);

    build_font(r);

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
    render_mesh *meshes[5] = { &r->base, &r->cap, &r->glass, &r->table, &r->wax };
    for (int i = 0; i < 5; i++)
        mesh_free(meshes[i]);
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
    if (r->layer_vao)
        glDeleteVertexArrays(1, &r->layer_vao);
    view_cache_free(&r->cache);
    free(r->diag_data);
    free(r);
}

/* ---- Drawing -------------------------------------------------------------------------------- */

static void uniform_rgb(GLint loc, lava_rgb c)
{
    glUniform3f(loc, c.r, c.g, c.b);
}

static float clamp01(float v)
{
    if (!(v > 0.0f))
        return 0.0f;
    return v > 1.0f ? 1.0f : v;
}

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
}

static int upload_lamp(lava_render *r, const lava_scene *s, char *err, size_t err_size)
{
    if (!geometry_ok(s->base, "base", err, err_size) ||
        !geometry_ok(s->cap, "cap", err, err_size) ||
        !geometry_ok(s->glass, "glass", err, err_size) ||
        !geometry_ok(s->liquid, "liquid", err, err_size))
        return -1;
    upload_static(&r->base, s->base);
    upload_static(&r->cap, s->cap);
    upload_static(&r->glass, s->glass);
    lamp_extent(r, s);
    r->have_lamp = 1;
    r->lamp_serial = s->lamp_serial;
    return 0;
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

static void draw_diagnostics(lava_render *r, const lava_scene *s, int height)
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
    stream(GL_ARRAY_BUFFER, &r->diag_cap,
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
static void rects_add(rect_set *s, const int q[4])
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

static void rects_all(rect_set *s, int width, int height)
{
    const int all[4] = { 0, 0, width, height };
    s->n = 1;
    memcpy(s->r[0], all, sizeof all);
}

/* The text from the top left, with its shadow; adds the pixels it covers to dirty. */
static void draw_text(lava_render *r, const char *text, int width, int height,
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
    rects_add(dirty, box);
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

/* Per-frame light set-up shared by the materials. */
typedef struct frame_lights {
    float key[3], fill[3];
    float power;
    lava_rgb light;       /* bulb colour times power */
} frame_lights;

/* Binds a material's program with the frame's camera and lights; model NULL = identity. */
static const lit_program *use_lit(const lava_render *r, int mode, const lava_scene *s,
                                  const frame_lights *fl, const float model[16])
{
    static const float identity[16] = { 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1 };
    const lit_program *p = &r->lit[mode];
    glUseProgram(p->id);
    glUniformMatrix4fv(p->view, 1, GL_FALSE, s->view);
    glUniformMatrix4fv(p->proj, 1, GL_FALSE, r->projection);
    glUniformMatrix4fv(p->model, 1, GL_FALSE, model ? model : identity);
    glUniform3fv(p->eye, 1, s->eye);
    glUniform3fv(p->key, 1, fl->key);
    glUniform3fv(p->fill, 1, fl->fill);
    glUniform3fv(p->bulb, 1, s->light_position);
    uniform_rgb(p->light, fl->light);
    uniform_rgb(p->background, s->background);
    glUniform1f(p->power, fl->power);
    glUniform1f(p->glass_h, r->glass_height);
    return p;
}

/* Everything the cached view of the lamp depends on: the camera, the lamp, its colours and
   lights, the image size. Written field by field so that no padding is compared. */
static void view_key(const lava_render *r, const lava_scene *s, int width, int height,
                     float key[VIEW_KEY_FLOATS])
{
    float *k = key;
    memcpy(k, s->view, sizeof s->view); k += 16;
    memcpy(k, s->projection, sizeof s->projection); k += 16;
    memcpy(k, s->eye, sizeof s->eye); k += 3;
    const lava_rgb *colours[] = { &s->wax, &s->wax_hot, &s->liquid_colour, &s->glass_colour,
                                  &s->base_colour, &s->cap_colour, &s->background, &s->light };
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
   the near glass (drawn with the lamp's depth). */
static int view_cache_size(lava_render *r, int width, int height, char *err, size_t err_size)
{
    view_cache *c = &r->cache;
    if (c->lamp.fbo && c->width == width && c->height == height)
        return 0;
    view_cache_free(c);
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
                         err_size) != 0) {
        view_cache_free(c);
        return -1;
    }
    c->width = width;
    c->height = height;
    return 0;
}

static void frame_lights_of(const lava_scene *s, frame_lights *fl)
{
    view_dir_to_world(s->view, -0.8f, 0.25f, 0.55f, fl->key);
    view_dir_to_world(s->view, 0.7f, 0.1f, 0.7f, fl->fill);
    fl->power = clamp01(s->light_power);
    fl->light = (lava_rgb){ s->light.r * fl->power, s->light.g * fl->power,
                            s->light.b * fl->power };
}

/* One side of the bottle: its far wall (glass, then the liquid in front of it) or its near
   wall (liquid, then glass), in one pass. Depth-tested against the opaque parts but not
   written; pushed back a little so that ends coplanar with the base or cap lose to them
   without flicker. */
static void draw_bottle_side(const lava_render *r, const lava_scene *s, const frame_lights *fl,
                             int near)
{
    glEnable(GL_CULL_FACE);
    glCullFace(near ? GL_BACK : GL_FRONT);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glDepthMask(GL_FALSE);
    glEnable(GL_POLYGON_OFFSET_FILL);
    glPolygonOffset(1.0f, 4.0f);
    float lo = clamp01(s->liquid_opacity);
    float liquid_face = 1.0f - sqrtf(1.0f - lo);  /* two faces compose to liquid_opacity */
    const lit_program *p = use_lit(r, near ? MODE_BOTTLE_NEAR : MODE_BOTTLE_FAR, s, fl, NULL);
    uniform_rgb(p->colour, s->glass_colour);
    uniform_rgb(p->colour2, s->liquid_colour);
    glUniform1f(p->alpha, clamp01(s->glass_opacity));
    glUniform1f(p->liquid_alpha, s->liquid ? liquid_face : 0.0f);
    glUniform1f(p->thickness, r->glass_thickness);
    mesh_draw(&r->glass);
    glDisable(GL_POLYGON_OFFSET_FILL);
    glDepthMask(GL_TRUE);
    glDisable(GL_BLEND);
    glCullFace(GL_BACK);
    glDisable(GL_CULL_FACE);
}

/* The lamp without wax, into the bound framebuffer: opaque parts front to back (base and cap
   before the table they stand on, so the table's hidden pixels fail the depth test before
   they are shaded), then the bottle's far side and its near side. */
static void draw_lamp(const lava_render *r, const lava_scene *s, const frame_lights *fl)
{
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
    const lit_program *p = use_lit(r, MODE_METAL, s, fl, NULL);
    uniform_rgb(p->colour, s->base_colour);
    mesh_draw(&r->base);
    uniform_rgb(p->colour, s->cap_colour);
    mesh_draw(&r->cap);
    glDisable(GL_CULL_FACE);

    /* Table: a dark surface under the lamp with a pool of its light, fading out. Seen from
       below, it would hide the lamp (and fight with the base's bottom): then there is no
       table, as if the lamp stood on glass. */
    if (s->eye[1] > s->table_y && !s->transparent) {
        float tr = s->table_radius > 0.0f ? s->table_radius : 4.0f * r->lamp_radius;
        const float model[16] = { tr, 0, 0, 0, 0, 1, 0, 0, 0, 0, tr, 0, 0, s->table_y, 0, 1 };
        lava_rgb table = { s->background.r * 0.6f + 0.06f, s->background.g * 0.6f + 0.055f,
                           s->background.b * 0.6f + 0.05f };
        float pw = fl->power;
        lava_rgb pool = { 0.35f * (0.5f * fl->light.r + 0.5f * s->liquid_colour.r * pw),
                          0.35f * (0.5f * fl->light.g + 0.5f * s->liquid_colour.g * pw),
                          0.35f * (0.5f * fl->light.b + 0.5f * s->liquid_colour.b * pw) };
        p = use_lit(r, MODE_TABLE, s, fl, model);
        uniform_rgb(p->colour, table);
        uniform_rgb(p->colour2, pool);
        glUniform1f(p->table_radius, tr);
        glUniform1f(p->atten, 2.0f * r->lamp_radius);
        mesh_draw(&r->table);
    }

    draw_bottle_side(r, s, fl, 0);
    draw_bottle_side(r, s, fl, 1);
}

/* The pixels the wax can cover, from its bounding box's corners (the whole image when a
   corner lies behind the eye). Returns 0 when it is off the image. */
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
    float x0 = 1.0f, y0 = 1.0f, x1 = -1.0f, y1 = -1.0f;
    for (int c = 0; c < 8; c++) {
        float p[3] = { (c & 1) ? hi[0] : lo[0], (c & 2) ? hi[1] : lo[1],
                       (c & 4) ? hi[2] : lo[2] };
        float e[4], clip[4];
        for (int i = 0; i < 4; i++)
            e[i] = s->view[i] * p[0] + s->view[4 + i] * p[1] + s->view[8 + i] * p[2] +
                   s->view[12 + i];
        for (int i = 0; i < 4; i++)
            clip[i] = r->projection[i] * e[0] + r->projection[4 + i] * e[1] +
                      r->projection[8 + i] * e[2] + r->projection[12 + i] * e[3];
        if (!(clip[3] > 1e-6f) || !isfinite(clip[0]) || !isfinite(clip[1])) {
            x0 = y0 = -1.0f;
            x1 = y1 = 1.0f;
            break;
        }
        float nx = clip[0] / clip[3], ny = clip[1] / clip[3];
        x0 = nx < x0 ? nx : x0;
        x1 = nx > x1 ? nx : x1;
        y0 = ny < y0 ? ny : y0;
        y1 = ny > y1 ? ny : y1;
    }
    /* To pixels, one of margin for rounding, clamped to the image. */
    float px0 = floorf((x0 + 1.0f) * 0.5f * (float)width) - 1.0f;
    float px1 = ceilf((x1 + 1.0f) * 0.5f * (float)width) + 1.0f;
    float py0 = floorf((y0 + 1.0f) * 0.5f * (float)height) - 1.0f;
    float py1 = ceilf((y1 + 1.0f) * 0.5f * (float)height) + 1.0f;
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
    upload_stream(&r->wax, s->wax_mesh);
    glEnable(GL_SCISSOR_TEST);
    glScissor(rect[0], rect[1], rect[2], rect[3]);
    glEnable(GL_STENCIL_TEST);
    glStencilFunc(GL_ALWAYS, 1, 0xff);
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
    const lit_program *p = use_lit(r, per_vertex ? MODE_WAX_VERTEX : MODE_WAX, s, fl, NULL);
    uniform_rgb(p->colour, s->wax);
    uniform_rgb(p->colour2, s->wax_hot);
    glUniform1f(p->atten, 0.6f * r->glass_height);
    mesh_draw(&r->wax);
    glDisable(GL_CULL_FACE);
    glStencilFunc(GL_EQUAL, 1, 0xff);
    glStencilOp(GL_KEEP, GL_KEEP, GL_KEEP);
    glDisable(GL_DEPTH_TEST);
    glEnable(GL_BLEND);
    glBlendFunc(GL_ONE, GL_ONE_MINUS_SRC_ALPHA);
    glUseProgram(r->layer);
    glUniform1i(r->layer_tex, 0);
    glActiveTexture(GL_TEXTURE0);
    glBindTexture(GL_TEXTURE_2D, r->cache.glass);
    glBindVertexArray(r->layer_vao);
    glDrawArrays(GL_TRIANGLES, 0, 3);
    glBindTexture(GL_TEXTURE_2D, 0);
    glDisable(GL_BLEND);
    glEnable(GL_DEPTH_TEST);
    glDisable(GL_STENCIL_TEST);
    glDisable(GL_SCISSOR_TEST);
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
    if (!r->have_lamp || s->lamp_serial != r->lamp_serial) {
        if (upload_lamp(r, s, err, err_size) != 0)
            return -1;
    }
    const lava_geometry *wax = s->wax_mesh;
    if (wax && wax->index_count > 0 && !geometry_ok(wax, "wax", err, err_size))
        return -1;

    GLint target = 0;
    glGetIntegerv(GL_DRAW_FRAMEBUFFER_BINDING, &target);
    if (view_cache_size(r, width, height, err, err_size) != 0) {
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
    float key[VIEW_KEY_FLOATS];
    view_key(r, s, width, height, key);
    if (!c->valid || memcmp(key, c->key, sizeof key) != 0) {
        glBindFramebuffer(GL_FRAMEBUFFER, c->lamp.fbo);
        draw_lamp(r, s, &fl);
        /* The near side alone, over nothing, against the lamp's depth: what draw_wax lays
           over the wax. */
        glBindFramebuffer(GL_FRAMEBUFFER, c->glass_fbo);
        glClearColor(0.0f, 0.0f, 0.0f, 0.0f);
        glClear(GL_COLOR_BUFFER_BIT);
        draw_bottle_side(r, s, &fl, 1);
        memcpy(c->key, key, sizeof key);
        c->valid = 1;
        rects_all(&c->dirty, width, height);
    }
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
    int rect[4];
    if (wax && wax->index_count > 0 && wax_rect(r, s, width, height, rect)) {
        draw_wax(r, s, &fl, rect);
        rects_add(&c->dirty, rect);
    }
    if ((s->points && s->point_count) || (s->lines && s->line_count) ||
        (s->boxes && s->box_count)) {
        rects_all(&c->dirty, width, height);
        draw_diagnostics(r, s, height);
    }
    if (s->overlay_text && s->overlay_text[0])
        draw_text(r, s->overlay_text, width, height, &c->dirty);
    glBindVertexArray(0);
    glUseProgram(0);
    /* Into a framebuffer that still holds the last frame, only what changed is copied. */
    for (int i = 0; i < c->dirty.n; i++)
        rects_add(&changed, c->dirty.r[i]);
    if (!(r->target_synced && target == 0 && r->target_w == width && r->target_h == height))
        rects_all(&changed, width, height);
    r->target_synced = 0;
    glBindFramebuffer(GL_READ_FRAMEBUFFER, c->work.fbo);
    glBindFramebuffer(GL_DRAW_FRAMEBUFFER, (GLuint)target);
    r->changed.n = changed.n;
    for (int i = 0; i < changed.n; i++) {
        /* Upside down, work rows y..y+h are the target's height-y-h..height-y. */
        const int *k = changed.r[i];
        int ty = r->upside_down ? height - k[1] - k[3] : k[1];
        glBlitFramebuffer(k[0], r->upside_down ? k[1] + k[3] : k[1], k[0] + k[2],
                          r->upside_down ? k[1] : k[1] + k[3], k[0], ty, k[0] + k[2], ty + k[3],
                          GL_COLOR_BUFFER_BIT, GL_NEAREST);
        const int t[4] = { k[0], ty, k[2], k[3] };
        memcpy(r->changed.r[i], t, sizeof t);
    }
    glFrontFace(GL_CCW);
    glBindFramebuffer(GL_FRAMEBUFFER, (GLuint)target);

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
