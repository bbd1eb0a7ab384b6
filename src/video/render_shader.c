/* The renderer's shaders: one lit program per material (MODE), the diagnostics', the text's
   and the layer's, compiled and linked with their logs in the reason on failure. */
#include "render_internal.h"
#include "lamp_light.h"
#include "lavalamp/error.h"

#include <math.h>
#include <stdio.h>

_Static_assert(LAVA_BOTTLE_MAX_DEGREE == 8, "the shaders' u_radius_poly holds 9 coefficients");

static const char *const mode_names[MODE_COUNT] = { "table", "metal", "wax", "far bottle",
                                                    "near bottle", "wax lit per vertex",
                                                    "room glow", "coil" };

/* ---- Shaders ------------------------------------------------------------------------------ */

/* Put before both stages of every material (after #version and MODE): the uniforms, and the
   wax's lighting, which the wax runs per pixel (MODE_WAX) or per vertex (MODE_WAX_VERTEX).
   u_light is the bulb colour times its power; u_key/u_fill are world directions to lights
   fixed relative to the viewer (key upper left, fill right). u_lit is 1 for the lit look
   (render.h), 0 for the plain one. */
static const char *lit_common =
    "uniform mat4 u_view, u_proj, u_model;\n"
    "uniform vec3 u_eye, u_key, u_fill, u_colour, u_colour2, u_light, u_bulb, u_background;\n"
    "uniform float u_power, u_alpha, u_table_radius, u_glass_h, u_atten, u_thickness;\n"
    "uniform float u_liquid_alpha, u_lit, u_liquid_lit, u_index, u_light_cell;\n"
    "uniform sampler3D u_light_grid;\n"
    "uniform vec3 u_light_lo, u_light_span;\n"
    "uniform float u_radius_poly[9];\n"
    "uniform int u_radius_degree;\n"
    "uniform vec2 u_glow_a, u_glow_b;\n"
    "uniform float u_glow_reach;\n"
    "uniform vec3 u_glow;\n"
    /* the lamp's light on the wall behind it at pixel p, about the bottle's axis (u_glow_a
       to u_glow_b, pixels), strongest low down and gone at u_glow_reach from it (0: none);
       dithered by the pixel's hash, as a faint gradient over a dark background otherwise
       shows its 8-bit steps as rings */
    "vec3 room_glow(vec2 p) {\n"
    "    if (u_glow_reach <= 0.0) return vec3(0.0);\n"
    "    vec2 ab = u_glow_b - u_glow_a;\n"
    "    float t = clamp(dot(p - u_glow_a, ab) / max(dot(ab, ab), 1.0), 0.0, 1.0);\n"
    "    float q = length(p - u_glow_a - ab * t) / u_glow_reach;\n"
    "    float g = max(1.0 - q * q, 0.0);\n"
    "    float dither = fract(52.9829189 * fract(dot(p, vec2(0.06711056, 0.00583715))));\n"
    "    return u_glow * (g * g * g * (1.0 - 0.6 * t)) + (dither - 0.5) / 255.0;\n"
    "}\n"
    /* the share of the bulb's light that reaches the surface at p (normal n) from outside
       past the wax: read most of a light cell out from the surface, so that the grid's
       cells the wax fills do not shade the wax's own lit side */
    "float light_past_wax(vec3 p, vec3 n) {\n"
    "    return texture(u_light_grid, (p + n * u_light_cell - u_light_lo) / u_light_span).r;\n"
    "}\n"
    /* colours past 0.6 roll off towards 1 instead of clipping (a rational curve, smooth at
       the knee: exp per pixel is dear on llvmpipe): wax by the bulb is bright without
       turning flat white */
    "vec3 soft_clip(vec3 c) {\n"
    "    vec3 over = max(c - 0.6, 0.0);\n"
    "    return min(c, 0.6) + 0.4 * over / (over + 0.4);\n"
    "}\n"
    /* wax at p (unit normal n, unit direction v to the eye). Plain: lit from the bulb below
       with wrapped diffuse (wax scatters), light through thin edges, a highlight. Lit: the
       bulb's light as it reaches p past the wax (`past`, read per vertex: the light is soft;
       so the side away from the bulb and the inside of a thick pool are dark, thin parts
       glow), scattered through the wax and
       deepened in colour on the way; the room is dark, so the key light is faint; wax in
       the liquid barely reflects (indices 1.44 against 1.37), so its sheen is soft */
    "vec3 wax_colour(vec3 n, vec3 v, vec3 p, float temp, float past) {\n"
    "    float ndv = max(dot(n, v), 0.0);\n"
    "    float t = clamp(temp, 0.0, 1.0);\n"
    "    vec3 base = mix(u_colour, u_colour2, t);\n"
    "    vec3 tb = u_bulb - p;\n"
    "    float d = length(tb);\n"
    "    vec3 l = tb / max(d, 1e-4);\n"
    "    float att = 1.0 / (1.0 + (d / u_atten) * (d / u_atten));\n"
    "    float key = max(dot(n, u_key), 0.0) * 0.3 + max(dot(n, u_fill), 0.0) * 0.12;\n"
    "    float rim = (1.0 - ndv) * (1.0 - ndv);\n"
    "    float s2 = max(dot(n, normalize(u_key + v)), 0.0); s2 *= s2;\n"
    "    float s8 = s2 * s2; s8 *= s8;\n"
    "    if (u_lit > 0.5) {\n"
    "        float wrap = max((dot(n, l) + 0.8) / 1.8, 0.0);\n"
    "        vec3 lit = u_light * (att * past);\n"
    "        vec3 deep = min(base * base * 1.6, vec3(1.0));\n"
    "        float clear = 0.35 + 0.65 * t;\n"   /* cold wax is cloudy: less light goes through */
    "        float y = clamp(p.y / max(u_glass_h, 1e-3), 0.0, 1.0);\n"
    "        vec3 c = base * (0.08 + 0.3 * key);\n"
    "        c += base * u_light * (0.45 * exp(-1.5 * y));\n"   /* the glowing liquid around */
    "        c += base * lit * (1.4 * wrap);\n"
    "        c += mix(base, deep, 0.6) * lit * (clear * (0.8 + 1.0 * rim));\n"
    "        c += u_colour2 * t * 0.15 * u_power;\n"
    "        return soft_clip(c + vec3(s8 * s2 * 0.05));\n"
    "    }\n"
    "    float wrap = max((dot(n, l) + 0.5) / 1.5, 0.0);\n"
    "    vec3 c = base * (0.14 + key);\n"
    "    c += base * u_light * (1.8 * wrap * att + 0.5 * rim * att);\n"
    "    c += u_colour2 * t * 0.2 * u_power;\n"
    "    return c + vec3(s8 * s8 * s8 * s2 * s2 * s2 * 0.2);   /* ^30 by squaring: pow is slow */\n"
    "}\n";

/* The inner radius of the glass at height y (the theme's polynomial), and where a point in
   the liquid is seen through the glass: the bottle full of liquid is a lens across its
   axis. Seen from the eye's side, a sight line that meets the inner wall at offset b from
   the axis bends towards the axis there (Snell, index u_index against air; the thin glass
   shifts it but does not turn it) and goes straight on; the point is drawn at the offset b
   of the sight line that reaches it (found by bisection; a point no line reaches is drawn
   at the outline). Near the axis the middle of the bottle shows u_index times wider;
   towards the glass it is squeezed into the outline. Heights are left alone. */
static const char *lens_source =
    "float inner_radius(float y) {\n"
    "    float t = clamp(y / u_glass_h, 0.0, 1.0), r = 0.0;\n"
    "    for (int i = u_radius_degree; i >= 0; i--) r = r * t + u_radius_poly[i];\n"
    "    return r;\n"
    "}\n"
    "vec3 seen_through_glass(vec3 p) {\n"
    "    float R = inner_radius(p.y);\n"
    "    float el = length(u_eye.xz);\n"
    "    if (u_index <= 1.0001 || el < 1e-3 || !(R > 0.0)) return p;\n"
    "    vec2 d = -u_eye.xz / el, side = vec2(-d.y, d.x);\n"
    "    float u = dot(p.xz, side), w = dot(p.xz, d), au = abs(u);\n"
    "    float lo = 0.0, hi = R;\n"
    "    for (int i = 0; i < 12; i++) {\n"
    "        float b = 0.5 * (lo + hi);\n"
    "        float s1 = b / R, c1 = sqrt(max(1.0 - s1 * s1, 0.0));\n"
    "        float s2 = s1 / u_index, c2 = sqrt(1.0 - s2 * s2);\n"
    "        float tn = (s1 * c2 - c1 * s2) / max(c1 * c2 + s1 * s2, 1e-4);\n"
    "        if (b - (w + R * c1) * tn < au) lo = b; else hi = b;\n"
    "    }\n"
    "    vec2 xz = side * (sign(u) * 0.5 * (lo + hi)) + d * w;\n"
    "    return vec3(xz.x, p.y, xz.y);\n"
    "}\n";

static const char *lit_vs =
    "layout(location = 0) in vec3 a_pos;\n"
    "layout(location = 1) in vec3 a_normal;\n"
    "layout(location = 2) in float a_temp;\n"
    "out vec4 v_pos_temp;\n"
    "out vec3 v_normal;\n"
    "#if MODE == 5\n"
    "out vec3 v_colour;\n"
    "#elif MODE == 2\n"
    "out float v_past;\n"
    "#endif\n"
    /* the lit look draws the table again over itself: both must land on the same depths */
    "invariant gl_Position;\n"
    "void main() {\n"
    "#if MODE == 6\n"
    /*   the room's glow: one triangle over the image at the far plane, so that only the
         background's pixels pass the depth test */
    "    gl_Position = vec4(gl_VertexID == 1 ? 3.0 : -1.0, gl_VertexID == 2 ? 3.0 : -1.0,"
    " 1.0, 1.0);\n"
    "    v_pos_temp = vec4(0.0);\n"
    "    v_normal = vec3(0.0, 1.0, 0.0);\n"
    "    return;\n"
    "#endif\n"
    "    vec4 w = u_model * vec4(a_pos, 1.0);\n"
    "    v_pos_temp = vec4(w.xyz, a_temp);\n"
    "    v_normal = mat3(u_model) * a_normal;\n"
    "#if MODE == 2 || MODE == 5 || MODE == 7\n"
    "    gl_Position = u_proj * u_view * vec4(seen_through_glass(w.xyz), 1.0);\n"
    "#else\n"
    "    gl_Position = u_proj * u_view * w;\n"
    "#endif\n"
    "#if MODE == 2 || MODE == 5\n"
    "    float past = u_lit > 0.5 ? light_past_wax(w.xyz, normalize(v_normal)) : 1.0;\n"
    "#endif\n"
    "#if MODE == 5\n"
    /*   the wax's back faces are culled: no side to choose */
    "    v_colour = wax_colour(normalize(v_normal), normalize(u_eye - w.xyz), w.xyz, a_temp,\n"
    "                          past);\n"
    "#elif MODE == 2\n"
    "    v_past = past;\n"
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
    "#elif MODE == 2\n"
    "in float v_past;\n"
    "#endif\n"
    "out vec4 o_colour;\n"
    "void main() {\n"
    "#if MODE == 5\n"
    "    o_colour = vec4(v_colour, 1.0);\n"
    "#elif MODE == 6\n"
    "    o_colour = vec4(u_background + room_glow(gl_FragCoord.xy), 1.0);\n"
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
    "        o_colour = vec4(mix(c, u_background + room_glow(gl_FragCoord.xy), f), 1.0);\n"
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
    "#elif MODE == 7\n"
    /*       the coil: steel in the liquid, lit from the bulb below through the glass's bottom
             and by the glowing liquid around it, a soft highlight (the liquid dulls it) */
    "        vec3 l = normalize(u_bulb - v_pos);\n"
    "        float below = max(dot(n, l), 0.0);\n"
    "        float around = 0.5 + 0.5 * n.y;\n"
    "        float sh = max(dot(n, normalize(l + v)), 0.0); sh *= sh; sh *= sh; sh *= sh;\n"
    "        vec3 c = u_colour * (0.05 + 0.15 * max(dot(n, u_key), 0.0));\n"
    "        c += u_colour * u_light * (0.7 * below + 0.08 * around);\n"
    "        c += u_light * sh * 0.3;\n"
    "        o_colour = vec4(c, 1.0);\n"
    "#elif MODE == 2\n"
    "        o_colour = vec4(wax_colour(n, v, v_pos, v_temp, v_past), 1.0);\n"
    "#else\n"
    /*       the bottle, MODE 3 its far wall, MODE 4 its near wall: glass (thin tint face-on,
             more opaque and bright towards the outline, a sharp key highlight on the near
             side) composed with the liquid beside it, when the line of sight crosses the
             liquid at all (not in the band of bare glass at the outline). One pass per side
             instead of separate glass and liquid passes halves the blending work. */
    "        float fr = 1.0 - ndv;\n"
    "        float fres = fr * fr * fr;\n"
    "        float ag = u_alpha + (1.0 - u_alpha) * 0.6 * fres;\n"
    /*       closest approach of the sight line to the axis, against the inner radius here */
    "        vec2 sxz = v.xz;\n"
    "        float sl = length(sxz);\n"
    "        float closest = sl > 1e-5 ? abs(v_pos.x * sxz.y - v_pos.z * sxz.x) / sl : 0.0;\n"
    "        float inner = length(v_pos.xz) - u_thickness;\n"
    "        float la = (closest < inner || abs(n.y) > 0.99) ? u_liquid_alpha : 0.0;\n"
    "        vec3 glass = u_colour * ag + vec3(0.25) * fres;\n"
    "#if MODE == 4\n"
    "        float hs = max(dot(n, normalize(u_key + v)), 0.0);\n"
    "        float h16 = hs * hs; h16 *= h16; h16 *= h16; h16 *= h16;\n"
    "        float h64 = h16 * h16; h64 *= h64;\n"
    "        glass += vec3(h64 * h16 * 0.9);   /* hs^80 by squaring: pow is slow on llvmpipe */\n"
    "#endif\n"
    /*       the bulb's glow in the liquid, strongest low down; the full look adds it each
             frame past the wax instead (render_light.c) */
    "        float y = clamp(v_pos.y / max(u_glass_h, 1e-3), 0.0, 1.0);\n"
    "        float glow = (1.0 - u_liquid_lit) * 0.8 * u_power * exp(-2.5 * y);\n"
    "        vec3 liquid = u_colour2 * (0.9 + glow) * la;\n"
    /*       the lit looks' meniscus, where the liquid meets the cap: seen from below its top
             is a mirror (total internal reflection: the sight line meets it nearly edge-on)
             showing the lit liquid under it, a band on the near side just under the cap, the
             liquid drawn up the wall a bright line at its edge and on the far side */
    "        float top = u_glass_h - v_pos.y;\n"
    "        if (u_lit > 0.5 && la > 0.0 && top > 0.0 && top < 0.1 * u_glass_h) {\n"
    "            float R = inner_radius(u_glass_h);\n"
    "            vec3 lit_below = u_colour2 * (1.0 + 0.6 * u_power) * la;\n"
    "            float wall = 1.0 - smoothstep(0.0, 0.012 * R + 0.04, top);\n"
    "#if MODE == 4\n"
    "            vec3 radial = normalize(vec3(v_pos.x, 0.0, v_pos.z));\n"
    "            vec3 d = -v;\n"
    "            vec3 across = (d - radial * dot(d, radial)) / u_index;\n"
    "            vec3 inside = across - radial * sqrt(max(1.0 - dot(across, across), 0.0));\n"
    "            if (inside.y > 1e-4) {\n"
    "                vec2 q = v_pos.xz + inside.xz * (top / inside.y);\n"
    "                float under = 1.0 - smoothstep(0.94 * R, R, length(q));\n"
    "                liquid = mix(liquid, lit_below, under);\n"
    "                wall = max(wall, under * smoothstep(0.8 * R, 0.97 * R, length(q)));\n"
    "            }\n"
    "#endif\n"
    "            liquid += lit_below * (0.6 * wall);\n"
    "        }\n"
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
const char *const lava_render_fullscreen_vs =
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

GLuint lava_render_program(const char *prefix, const char *vs_src, const char *fs_src,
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

int lava_render_programs(lava_render *r, char *err, size_t err_size)
{
    for (int m = 0; m < MODE_COUNT; m++) {
        char prefix[8192];
        if (snprintf(prefix, sizeof prefix, "#version 330 core\n#define MODE %d\n%s%s", m,
                     lit_common, lens_source) >= (int)sizeof prefix) {
            lava_fail(err, err_size, "the %s shader's prefix is too long", mode_names[m]);
            return -1;
        }
        lit_program *lp = &r->lit[m];
        lp->id = lava_render_program(prefix, lit_vs, lit_fs, mode_names[m], err, err_size);
        if (!lp->id)
            return -1;
#define LIT(name) lp->name = glGetUniformLocation(lp->id, "u_" #name)
        LIT(view); LIT(proj); LIT(model); LIT(eye); LIT(key); LIT(fill); LIT(colour);
        LIT(colour2); LIT(light); LIT(bulb); LIT(background); LIT(power); LIT(alpha);
        LIT(table_radius); LIT(glass_h); LIT(atten); LIT(thickness); LIT(liquid_alpha);
        LIT(lit); LIT(liquid_lit); LIT(light_cell); LIT(light_grid); LIT(light_lo);
        LIT(light_span); LIT(index);
        LIT(radius_poly); LIT(radius_degree); LIT(glow_a); LIT(glow_b); LIT(glow_reach);
        LIT(glow);
#undef LIT
    }
    r->diag = lava_render_program(NULL, diag_vs, diag_fs, "diagnostics", err, err_size);
    r->text = r->diag ? lava_render_program(NULL, text_vs, text_fs, "text", err, err_size) : 0;
    if (!r->text)
        return -1;
    r->du.view = glGetUniformLocation(r->diag, "u_view");
    r->du.proj = glGetUniformLocation(r->diag, "u_proj");
    r->du.scale = glGetUniformLocation(r->diag, "u_scale");
    r->du.round = glGetUniformLocation(r->diag, "u_round");
    r->tu.viewport = glGetUniformLocation(r->text, "u_viewport");
    r->tu.offset = glGetUniformLocation(r->text, "u_offset");
    r->tu.colour = glGetUniformLocation(r->text, "u_colour");
    r->tu.font = glGetUniformLocation(r->text, "u_font");
    r->tu.up = glGetUniformLocation(r->text, "u_up");
    r->layer = lava_render_program(NULL, lava_render_fullscreen_vs, layer_fs, "layer", err, err_size);
    if (!r->layer)
        return -1;
    r->layer_tex = glGetUniformLocation(r->layer, "u_layer");

    glGenVertexArrays(1, &r->layer_vao);
    return 0;
}

/* Binds a material's program with the frame's camera and lights; model NULL = identity. */
const lit_program *lava_render_use_lit(const lava_render *r, int mode, const lava_scene *s,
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
    /* The lit look's light and lens; the plain look has neither (u_index 1: no lens). */
    int lit = s->look >= LAVA_LOOK_LIT && s->lamp_light;
    glUniform1f(p->lit, lit ? 1.0f : 0.0f);
    glUniform1f(p->liquid_lit, lava_render_effect(s, LAVA_EFFECT_LIQUID) ? 1.0f : 0.0f);
    glUniform1i(p->light_grid, UNIT_LIGHT);
    glUniform3fv(p->light_lo, 1, fl->light_lo);
    glUniform3fv(p->light_span, 1, fl->light_span);
    float cell = fmaxf(fl->light_span[0] / LAVA_LIGHT_ACROSS, fl->light_span[1] / LAVA_LIGHT_UP);
    glUniform1f(p->light_cell, 0.7f * cell);
    glUniform1f(p->index, lava_render_effect(s, LAVA_EFFECT_LENS) && s->liquid_index > 1.0f
                              ? s->liquid_index : 1.0f);
    float poly[LAVA_BOTTLE_MAX_DEGREE + 1] = {0};
    int degree = s->bottle.degree;
    degree = degree < 0 ? 0 : degree > LAVA_BOTTLE_MAX_DEGREE ? LAVA_BOTTLE_MAX_DEGREE : degree;
    for (int i = 0; i <= degree; i++)
        poly[i] = (float)s->bottle.coeff[i];
    glUniform1fv(p->radius_poly, LAVA_BOTTLE_MAX_DEGREE + 1, poly);
    glUniform1i(p->radius_degree, degree);
    glUniform2fv(p->glow_a, 1, fl->glow_a);
    glUniform2fv(p->glow_b, 1, fl->glow_b);
    glUniform1f(p->glow_reach, fl->glow_reach);
    uniform_rgb(p->glow, fl->glow);
    return p;
}
