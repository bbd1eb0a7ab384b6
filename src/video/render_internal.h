/* What the renderer's files share (private to src/video/render*.c): its GL objects, the view
   cache, the materials' programs and the steps one file hands another. */
#ifndef LAVA_VIDEO_RENDER_INTERNAL_H
#define LAVA_VIDEO_RENDER_INTERNAL_H

#include "render.h"
#include "gl.h"

#define TEXT_MAX_CHARS 256
#define DIAG_MAX_VERTICES (1u << 22)   /* 4M: beyond this diagnostics are cut, not grown */
#define DIAG_FLOATS 7                  /* position, rgb, size */
#define TABLE_SEGMENTS 96

enum { MODE_TABLE = 0, MODE_METAL = 1, MODE_WAX = 2, MODE_BOTTLE_FAR = 3, MODE_BOTTLE_NEAR = 4,
       MODE_WAX_VERTEX = 5, MODE_ROOM = 6, MODE_COIL = 7, MODE_COUNT };

/* Texture units: the layer's, and the bulb's light past the wax (the wax samples it). */
enum { UNIT_LAYER = 0, UNIT_LIGHT = 1 };

/* The stencil's bits: the wax this frame, and (in the view cache) the pixels the glass
   covers and those where the table shows. */
#define LAVA_RENDER_STENCIL_WAX 1
#define LAVA_RENDER_STENCIL_GLASS 2
#define LAVA_RENDER_STENCIL_TABLE 4
#define LAVA_RENDER_STENCIL_REDRAWN 8   /* behind the glass, drawn again: see render_light.c */

/* The lit look's liquid glow as a sheet of rows up the bottle and columns across it, lit per
   vertex, the pixels only interpolating: a 3D texture lookup a pixel cost 1.9 ms a frame at
   600x900 on llvmpipe, this 0.6 ms (a vertex every second light cell, up and across: the
   wax's shadow in the liquid is soft; llvmpipe's setup costs about 0.5 us a triangle). */
#define SHEET_ROWS 20
#define SHEET_COLUMNS 8
#define SHEET_VERTICES (SHEET_ROWS * SHEET_COLUMNS * 6)


/* One material's program and its uniforms (-1 for those its MODE does not use). */
typedef struct lit_program {
    GLuint id;
    GLint view, proj, model, eye, key, fill, colour, colour2, light, bulb, background, power,
          alpha, table_radius, glass_h, atten, thickness, liquid_alpha, lit, liquid_lit, light_cell,
          light_grid, light_lo, light_span, index, radius_poly, radius_degree, glow_a, glow_b,
          glow_reach, glow;
} lit_program;

/* A framebuffer of the image's size: 8-bit RGBA colour (a texture), depth with stencil. */
typedef struct render_target {
    GLuint fbo, colour, depth;
} render_target;

#define VIEW_KEY_FLOATS 78

/* A few rectangles (x, y, w, h) of the image: see lava_render_rects_add. */
typedef struct rect_set {
    int n;
    int r[LAVA_RENDER_RECTS][4];
} rect_set;

/* The lamp without wax as the camera sees it (colour and depth), kept while the view does not
   change; and the framebuffer each frame is composed in. */
typedef struct view_cache {
    render_target lamp, work;
    GLuint glass_fbo, glass;      /* the near side of the bottle alone: see render_draw.c */
    GLuint far_fbo, far_glass;    /* ... and its far side */
    int width, height;
    int valid;
    float key[VIEW_KEY_FLOATS];   /* what the lamp image was drawn for (lava_render_view_key) */
    rect_set dirty;               /* where the work image differs from the lamp */
} view_cache;

/* The full look's bloom (render_bloom.c): its programs, a linear sampler for reading the
   frame, and two small images of the frame's size over its scale. */
typedef struct render_bloom {
    GLuint bright, blur, glow, linear;
    GLint bright_src, bright_texel, bright_scale, blur_src, blur_step, glow_src, glow_size,
          glow_strength;
    GLuint fbo[2], tex[2];
    int w, h;
} render_bloom;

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

    render_mesh base, cap, glass, table, wax, coil;
    int have_lamp;
    unsigned lamp_serial;
    float glass_height, glass_thickness, lamp_radius, glass_radius;

    GLuint diag_vao, diag_vbo;
    GLsizeiptr diag_cap;
    float *diag_data;             /* staging, grows only */
    size_t diag_data_cap;         /* in vertices */

    view_cache cache;
    int keep_target;              /* framebuffer 0 keeps what is copied into it */
    int target_synced;            /* ... and holds the work image as it is now */
    int target_w, target_h;
    int target_x, target_y;       /* framebuffer 0: where the frame's lower-left corner goes */
    rect_set changed;             /* what the last call changed in its framebuffer */
    float projection[16];         /* this frame's, turned when upside_down */
    int upside_down;              /* the frame is composed upside down: see lava_render_draw */
    /* Stage timing (lava_render_time_next_frame): asked for the next frame, under way in
       this one, the wall clock at the last stage's end, the sums and the frames timed. */
    int time_next, timing;
    double stage_mark;
    double stage_sum[LAVA_STAGE_COUNT];
    int stage_frames;

    /* The bulb's light past the wax (lava_lamp_light) as a 3D texture, and the grid it
       was last filled from. */
    GLuint light_tex;
    unsigned light_serial;
    int light_filled;
    /* The lit look's liquid glow (render_light.c): its sheet's buffers and staging. */
    GLuint sheet_vao, sheet_vbo;
    float sheet_data[SHEET_VERTICES * DIAG_FLOATS];
    lava_rgb table_pool;          /* the table's light as the view cache holds it */

    GLuint text_vao, text_vbo, font_tex;
    GLuint layer, layer_vao;      /* draws a cached layer over the scissor box */
    GLint layer_tex;
    lava_rgb room_glow;           /* the glow on the room as the view cache holds it */
    render_bloom bloom;
    float text_data[TEXT_MAX_CHARS * 6 * 4];

    char info[256];
};

/* Per-frame light set-up shared by the materials. */
typedef struct frame_lights {
    float key[3], fill[3];
    float power;
    lava_rgb light;       /* bulb colour times power */
    float light_lo[3], light_span[3];   /* the light grid's box (the lit look) */
    /* The lamp's glow on the room behind it (render_light.c): its colour at its brightest
       (none in the plain look), the bottle's axis in pixels and its reach (0: none). */
    lava_rgb glow;
    float glow_a[2], glow_b[2], glow_reach;
    int glow_rect[4];
} frame_lights;

/* ---- Across the files ----------------------------------------------------------------------- */

/* Builds every material's program and the diagnostics, text and layer programs, with their
   uniforms; -1 with a reason (render_shader.c). */
int lava_render_programs(lava_render *r, char *err, size_t err_size);

/* One triangle over the whole image (the scissor box cuts it): the vertex shader of the
   layer and of the bloom's passes (render_shader.c). */
extern const char *const lava_render_fullscreen_vs;

/* Compiles prefix + each stage's source (the prefix carries #version and defines; may be
   NULL) and links them; 0 with the logs in the reason, naming the program (render_shader.c). */
GLuint lava_render_program(const char *prefix, const char *vs_src, const char *fs_src,
                           const char *name, char *err, size_t err_size);

/* Binds a material's program with the frame's camera and lights; model NULL = identity
   (render_shader.c). */
const lit_program *lava_render_use_lit(const lava_render *r, int mode, const lava_scene *s,
                                       const frame_lights *fl, const float model[16]);

/* A mesh's VAO and buffers, laid out as lava_vertex (render_mesh.c). */
void lava_render_mesh_init(render_mesh *m);

/* Frees a mesh's GL objects (render_mesh.c). */
void lava_render_mesh_free(render_mesh *m);

/* Whether geometry g is safe to hand GL (its indices inside its vertices); else 0 with a
   reason naming it (render_mesh.c). */
int lava_render_geometry_ok(const lava_geometry *g, const char *name, char *err,
                            size_t err_size);

/* Refills a streamed buffer whose storage only grows (render_mesh.c). */
void lava_render_stream(GLenum target, GLsizeiptr *cap, GLsizeiptr size, const void *data);

/* Streams g into mesh m (render_mesh.c). */
void lava_render_upload_stream(render_mesh *m, const lava_geometry *g);

/* Draws mesh m's triangles (render_mesh.c). */
void lava_render_mesh_draw(const render_mesh *m);

/* Uploads the unit disc the table is drawn from (render_mesh.c). */
void lava_render_build_table(render_mesh *m);

/* Uploads the scene's lamp parts and measures them; -1 with a reason (render_mesh.c). */
int lava_render_upload_lamp(lava_render *r, const lava_scene *s, char *err, size_t err_size);

/* The diagnostics' VAO (render_diag.c). */
void lava_render_diag_init(lava_render *r);

/* A VAO and buffer of the diagnostics' vertices (position, rgb, size: DIAG_FLOATS), drawn by
   the diagnostics' program; left bound (render_diag.c). */
void lava_render_coloured_vertices(GLuint *vao, GLuint *vbo);

/* Draws the scene's points, lines and boxes (render_diag.c). */
void lava_render_draw_diagnostics(lava_render *r, const lava_scene *s, int height);

/* The font texture and the text's VAO (render_text.c). */
void lava_render_font_init(lava_render *r);

/* Draws the scene's overlay text with its shadow (a menu on its panel) as
   lava_render_text_layout places it; adds the pixels it covers to dirty (render_text.c). */
void lava_render_draw_text(lava_render *r, const lava_scene *s, int width, int height,
                           rect_set *dirty);

/* Adds rectangle q to the set, merged where that costs nothing (render_cache.c). */
void lava_render_rects_add(rect_set *s, const int q[4]);

/* The set as the whole image (render_cache.c). */
void lava_render_rects_all(rect_set *s, int width, int height);

/* Everything the cached view of the lamp depends on (render_cache.c). */
void lava_render_view_key(const lava_render *r, const lava_scene *s, int width, int height,
                          float key[VIEW_KEY_FLOATS]);

/* (Re)allocates the view cache's framebuffers for the image size; -1 with a reason
   (render_cache.c). */
int lava_render_cache_size(lava_render *r, int width, int height, char *err, size_t err_size);

/* Frees the view cache's framebuffers (render_cache.c). */
void lava_render_cache_free(view_cache *c);

/* Where world point p lands in the image, in pixels (the framebuffer's: turned when the
   frame is upside down); 0 when it lies behind the eye (render_draw.c). */
int lava_render_project(const lava_render *r, const lava_scene *s, const float p[3], int width,
                        int height, float xy[2]);

/* The bottle's glass over what is behind it in the lamp framebuffer, within rect and where
   the stencil passes (as the caller set it): the far side's cached texels laid over it, then
   the near side's (render_draw.c). */
void lava_render_compose_glass(const lava_render *r, const int rect[4]);

/* Draws the layer texture tex over the scissor box, each pixel its texel (render_draw.c). */
void lava_render_layer(const lava_render *r, GLuint tex);

/* The pixels a box (world cm) can cover, from its corners (the whole image when a corner
   lies behind the eye); 0 when it is off the image (render_draw.c). */
int lava_render_box_rect(const lava_render *r, const lava_scene *s, const float lo[3],
                         const float hi[3], int width, int height, int rect[4]);

/* Whether the table is drawn, its transform (the unit disc scaled to its reach, which is
   returned) and how far its pool of light spreads (render_draw.c). */
int lava_render_table_shown(const lava_scene *s);
float lava_render_table_model(const lava_render *r, const lava_scene *s, float model[16]);
float lava_render_table_atten(const lava_render *r);

/* Whether the scene's look has this effect (LAVA_EFFECT_*) and has not left it out. */
static inline int lava_render_effect(const lava_scene *s, unsigned effect)
{
    lava_look least = effect & (LAVA_EFFECT_LIQUID | LAVA_EFFECT_BLOOM) ? LAVA_LOOK_FULL
                                                                       : LAVA_LOOK_LIT;
    return s->look >= least && s->lamp_light && !(s->effects_off & effect);
}

/* The lit look (render_light.c): whether the scene has it; the sheet's buffers; the table's
   light for this frame (either look) and the plain look's fixed one, the table drawn with
   a light; the glow on the room for this frame (frame_lights), drawn on the background's
   pixels (those the cleared depth still holds) of the bound framebuffer; the table's light
   and the room's glow brought up to date in the view cache when they stepped; the liquid's glow past the wax over the work image. The last two add what they
   change to the cache's dirty rectangles. */
int lava_render_look_lit(const lava_scene *s);
void lava_render_light_init(lava_render *r);
void lava_render_light_free(lava_render *r);
lava_rgb lava_render_table_pool(const lava_scene *s, const frame_lights *fl);
lava_rgb lava_render_table_pool_fixed(const lava_scene *s, const frame_lights *fl);
void lava_render_table(const lava_render *r, const lava_scene *s, const frame_lights *fl,
                       lava_rgb pool);
void lava_render_room_glow(const lava_render *r, const lava_scene *s, frame_lights *fl,
                           int width, int height);
void lava_render_draw_room_glow(const lava_render *r, const lava_scene *s,
                                const frame_lights *fl);
void lava_render_relight_room(lava_render *r, const lava_scene *s, const frame_lights *fl,
                              int width, int height);
void lava_render_draw_liquid_light(lava_render *r, const lava_scene *s, const frame_lights *fl,
                                   int width, int height);

/* The full look's bloom: its programs (-1 with a reason), freed; drawn over the bound work
   image, adding what it covers to the cache's dirty rectangles (render_bloom.c). */
int lava_render_bloom_init(lava_render *r, char *err, size_t err_size);
void lava_render_bloom_free(lava_render *r);
void lava_render_draw_bloom(lava_render *r, const lava_scene *s, int width, int height);

/* ---- Small helpers ------------------------------------------------------------------------- */

static inline void uniform_rgb(GLint loc, lava_rgb c)
{
    glUniform3f(loc, c.r, c.g, c.b);
}

static inline float clamp01(float v)
{
    if (!(v > 0.0f))
        return 0.0f;
    return v > 1.0f ? 1.0f : v;
}

#endif
