/* Lathes the lamp: each profile (base and cap sections, glass, liquid) is swept around the y
   axis into rings of vertices joined by quads, with discs and annuli closing ends and steps. */
#include "lathe.h"
#include "coil.h"

#include <math.h>
#include <string.h>

#define LATHE_MAX_SEGMENTS 1024
#define LATHE_MAX_RINGS 4096
#define LATHE_MAX_RADIUS 1.0e4
#define LATHE_PI 3.14159265358979323846

typedef struct lathe_ctx {
    lava_geometry *g;
    int segments;
    double sn[LATHE_MAX_SEGMENTS], cs[LATHE_MAX_SEGMENTS];
} lathe_ctx;

/* A profile evaluated at u in [0, 1] from its bottom to its top: height, radius, dr/dy. */
typedef void lathe_profile_fn(const void *user, double u, double *y, double *r, double *dr);

static double clean_radius(double r)
{
    if (!isfinite(r) || r < 0.0)
        return 0.0;
    return r > LATHE_MAX_RADIUS ? LATHE_MAX_RADIUS : r;
}

static int usable_height(double h)
{
    return isfinite(h) && h > 0.0 && h < 1.0e5;
}

int lava_lathe_rings(double height, double step)
{
    if (!isfinite(step) || step < 0.05)
        step = 0.05;
    if (!usable_height(height))
        return 2;
    double n = ceil(height / step);
    if (n > LATHE_MAX_RINGS - 1)
        n = LATHE_MAX_RINGS - 1;
    return n < 1.0 ? 2 : (int)n + 1;
}

/* ---- Profiles ---------------------------------------------------------------------------- */

typedef struct section_profile {
    const lava_section *section;
    double y0;
} section_profile;

static double section_r(const lava_section *s, double u)
{
    return clean_radius(lava_section_radius(s, u));
}

static void section_eval(const void *user, double u, double *y, double *r, double *dr)
{
    const section_profile *p = user;
    const lava_section *s = p->section;
    *y = p->y0 + u * s->height;
    *r = section_r(s, u);
    /* Central difference, one-sided at the ends: works for every shape lava_section_radius
       knows without repeating its formulas here. */
    const double h = 1e-4;
    double ua = u - h < 0.0 ? 0.0 : u - h;
    double ub = u + h > 1.0 ? 1.0 : u + h;
    double d = (section_r(s, ub) - section_r(s, ua)) / ((ub - ua) * s->height);
    *dr = isfinite(d) ? d : 0.0;
}

typedef struct bottle_profile {
    const lava_bottle *bottle;
    int degree;
    double thickness;     /* added to the inner radius: 0 for the liquid */
} bottle_profile;

static void bottle_eval(const void *user, double u, double *y, double *r, double *dr)
{
    const bottle_profile *p = user;
    const lava_bottle *b = p->bottle;
    double value = 0.0, slope = 0.0;
    for (int i = p->degree; i >= 0; i--) {
        slope = slope * u + value;    /* Horner for the polynomial and its derivative */
        value = value * u + b->coeff[i];
    }
    *y = u * b->height;
    *r = clean_radius(value + p->thickness);
    double d = slope / b->height;
    *dr = isfinite(d) ? d : 0.0;
}

/* ---- Emitters ------------------------------------------------------------------------------ */

/* Rings from u = 0 to 1 joined by quads; vertex normals from the slope, pointing outward. */
static int emit_profile(lathe_ctx *c, lathe_profile_fn *fn, const void *user, int rings,
                        float temperature)
{
    lava_geometry *g = c->g;
    int n = c->segments;
    if (lava_geometry_reserve(g, (uint32_t)(rings * n), (uint32_t)((rings - 1) * n * 6)) != 0)
        return -1;
    uint32_t first = g->vertex_count;
    for (int i = 0; i < rings; i++) {
        double y, r, dr;
        fn(user, (double)i / (rings - 1), &y, &r, &dr);
        /* Outward normal of (r sin a, y, r cos a) is (sin a, -dr/dy, cos a), normalised. */
        double len = sqrt(1.0 + dr * dr);
        for (int j = 0; j < n; j++) {
            float pos[3] = { (float)(r * c->sn[j]), (float)y, (float)(r * c->cs[j]) };
            float nor[3] = { (float)(c->sn[j] / len), (float)(-dr / len),
                             (float)(c->cs[j] / len) };
            lava_geometry_push_vertex(g, pos, nor, temperature);
        }
    }
    for (int i = 0; i + 1 < rings; i++) {
        for (int j = 0; j < n; j++) {
            uint32_t a = first + (uint32_t)(i * n + j);
            uint32_t b = first + (uint32_t)(i * n + (j + 1) % n);
            uint32_t d = a + (uint32_t)n, e = b + (uint32_t)n;
            /* a, b on the lower ring left to right seen from outside; d, e above them. */
            lava_geometry_push_triangle(g, a, b, e);
            lava_geometry_push_triangle(g, a, e, d);
        }
    }
    return 0;
}

/* A flat ring at height y between radii r_in and r_out, facing up (up = 1) or down; r_in 0
   makes a disc (one centre vertex). */
static int emit_annulus(lathe_ctx *c, double y, double r_in, double r_out, int up,
                        float temperature)
{
    lava_geometry *g = c->g;
    int n = c->segments;
    if (r_out <= r_in)
        return 0;
    float nor[3] = { 0.0f, up ? 1.0f : -1.0f, 0.0f };
    int disc = r_in <= 0.0;
    uint32_t nv = (uint32_t)(disc ? n + 1 : 2 * n);
    if (lava_geometry_reserve(g, nv, (uint32_t)(n * (disc ? 3 : 6))) != 0)
        return -1;
    uint32_t first = g->vertex_count;
    if (disc) {
        float centre[3] = { 0.0f, (float)y, 0.0f };
        lava_geometry_push_vertex(g, centre, nor, temperature);
    } else {
        for (int j = 0; j < n; j++) {
            float pos[3] = { (float)(r_in * c->sn[j]), (float)y, (float)(r_in * c->cs[j]) };
            lava_geometry_push_vertex(g, pos, nor, temperature);
        }
    }
    uint32_t outer = g->vertex_count;
    for (int j = 0; j < n; j++) {
        float pos[3] = { (float)(r_out * c->sn[j]), (float)y, (float)(r_out * c->cs[j]) };
        lava_geometry_push_vertex(g, pos, nor, temperature);
    }
    for (int j = 0; j < n; j++) {
        uint32_t o0 = outer + (uint32_t)j, o1 = outer + (uint32_t)((j + 1) % n);
        uint32_t i0 = disc ? first : first + (uint32_t)j;
        uint32_t i1 = disc ? first : first + (uint32_t)((j + 1) % n);
        /* (inner, outer_j, outer_j+1) turns counter-clockwise seen from +y. */
        if (up) {
            lava_geometry_push_triangle(g, i0, o0, o1);
            if (!disc)
                lava_geometry_push_triangle(g, i0, o1, i1);
        } else {
            lava_geometry_push_triangle(g, i0, o1, o0);
            if (!disc)
                lava_geometry_push_triangle(g, i0, i1, o1);
        }
    }
    return 0;
}

/* A flat step at height y from radius `below` (top of the lower part) to `above`. */
static int emit_step(lathe_ctx *c, double y, double below, double above, float temperature)
{
    if (below > above)
        return emit_annulus(c, y, above, below, 1, temperature);
    return emit_annulus(c, y, below, above, 0, temperature);
}

/* Stacks sections from y0 upward into c->g with flat steps where radii jump; the first step
   (from radius 0) closes the bottom, and a disc of temperature top_temperature closes the
   top (the base's top glows with the bulb). */
static int emit_sections(lathe_ctx *c, const lava_section *sections, int count, double y0,
                         double step, float top_temperature)
{
    if (count < 0)
        count = 0;
    if (count > LAVA_THEME_MAX_SECTIONS)
        count = LAVA_THEME_MAX_SECTIONS;
    double y = y0, prev_r = 0.0;
    for (int k = 0; k < count; k++) {
        const lava_section *s = &sections[k];
        if (!usable_height(s->height))
            continue;
        double r0 = section_r(s, 0.0);
        if (emit_step(c, y, prev_r, r0, 0.0f) != 0)
            return -1;
        section_profile p = { s, y };
        int rings = s->shape == LAVA_SECTION_CURVE ? lava_lathe_rings(s->height, step) : 2;
        if (emit_profile(c, section_eval, &p, rings, 0.0f) != 0)
            return -1;
        y += s->height;
        prev_r = section_r(s, 1.0);
    }
    return emit_annulus(c, y, 0.0, prev_r, 1, top_temperature);
}

static double sections_height(const lava_section *sections, int count)
{
    double h = 0.0;
    if (count > LAVA_THEME_MAX_SECTIONS)
        count = LAVA_THEME_MAX_SECTIONS;
    for (int k = 0; k < count; k++)
        if (usable_height(sections[k].height))
            h += sections[k].height;
    return h;
}

static int bottle_degree(const lava_bottle *b)
{
    if (b->degree < 0)
        return 0;
    return b->degree > LAVA_BOTTLE_MAX_DEGREE ? LAVA_BOTTLE_MAX_DEGREE : b->degree;
}

static double glass_thickness(const lava_theme *t)
{
    double th = t->glass_thickness;
    return isfinite(th) && th > 0.0 ? th : 0.0;
}

static int emit_bottle(lathe_ctx *c, const lava_theme *t, double thickness, double step)
{
    const lava_bottle *b = &t->bottle;
    if (!usable_height(b->height))
        return 0;
    bottle_profile p = { b, bottle_degree(b), thickness };
    double y, r_bottom, r_top, dr;
    bottle_eval(&p, 0.0, &y, &r_bottom, &dr);
    bottle_eval(&p, 1.0, &y, &r_top, &dr);
    if (emit_annulus(c, 0.0, 0.0, r_bottom, 0, 0.0f) != 0)
        return -1;
    if (emit_profile(c, bottle_eval, &p, lava_lathe_rings(b->height, step), 0.0f) != 0)
        return -1;
    return emit_annulus(c, b->height, 0.0, r_top, 1, 0.0f);
}

int lava_lathe_build_lamp_ex(const lava_theme *theme, const lava_lathe_options *options,
                             lava_lamp_geometry *out)
{
    if (!out)
        return -1;
    lava_geometry_clear(&out->base);
    lava_geometry_clear(&out->cap);
    lava_geometry_clear(&out->glass);
    lava_geometry_clear(&out->liquid);
    lava_geometry_clear(&out->coil);
    if (!theme)
        return -1;

    int segments = options ? options->segments : LAVA_LATHE_DEFAULT_SEGMENTS;
    double step = options ? options->step : LAVA_LATHE_DEFAULT_STEP;
    if (segments < 8)
        segments = 8;
    if (segments > LATHE_MAX_SEGMENTS)
        segments = LATHE_MAX_SEGMENTS;
    if (!isfinite(step) || step < 0.05)
        step = 0.05;
    if (step > 50.0)
        step = 50.0;

    lathe_ctx ctx;
    lathe_ctx *c = &ctx;
    memset(c, 0, sizeof *c);
    c->segments = segments;
    for (int j = 0; j < segments; j++) {
        double a = 2.0 * LATHE_PI * j / segments;
        c->sn[j] = sin(a);
        c->cs[j] = cos(a);
    }

    double base_h = sections_height(theme->base, theme->base_count);
    double bottle_h = usable_height(theme->bottle.height) ? theme->bottle.height : 0.0;

    c->g = &out->base;
    if (emit_sections(c, theme->base, theme->base_count, -base_h, step, 1.0f) != 0)
        goto fail;
    c->g = &out->cap;
    if (emit_sections(c, theme->cap, theme->cap_count, bottle_h, step, 0.0f) != 0)
        goto fail;
    c->g = &out->glass;
    if (emit_bottle(c, theme, glass_thickness(theme), step) != 0)
        goto fail;
    c->g = &out->liquid;
    if (emit_bottle(c, theme, 0.0, step) != 0 || lava_coil_build(theme, &out->coil) != 0)
        goto fail;
    return 0;

fail:
    lava_geometry_clear(&out->base);
    lava_geometry_clear(&out->cap);
    lava_geometry_clear(&out->glass);
    lava_geometry_clear(&out->liquid);
    lava_geometry_clear(&out->coil);
    return -1;
}

int lava_lathe_build_lamp(const lava_theme *theme, lava_lamp_geometry *out)
{
    return lava_lathe_build_lamp_ex(theme, NULL, out);
}

void lava_lathe_free(lava_lamp_geometry *out)
{
    if (!out)
        return;
    lava_geometry_free(&out->base);
    lava_geometry_free(&out->cap);
    lava_geometry_free(&out->glass);
    lava_geometry_free(&out->liquid);
    lava_geometry_free(&out->coil);
}

/* ---- Outline ------------------------------------------------------------------------------- */

static double sections_radius_at(const lava_section *sections, int count, double y0, double y)
{
    double best = 0.0, lo = y0;
    if (count > LAVA_THEME_MAX_SECTIONS)
        count = LAVA_THEME_MAX_SECTIONS;
    for (int k = 0; k < count; k++) {
        const lava_section *s = &sections[k];
        if (!usable_height(s->height))
            continue;
        double hi = lo + s->height;
        if (y >= lo && y <= hi) {
            double r = section_r(s, (y - lo) / s->height);
            if (r > best)
                best = r;
        }
        lo = hi;
    }
    return best;
}

static double glass_radius_at(const lava_theme *t, double y)
{
    const lava_bottle *b = &t->bottle;
    if (!usable_height(b->height) || y < 0.0 || y > b->height)
        return 0.0;
    bottle_profile p = { b, bottle_degree(b), glass_thickness(t) };
    double yy, r, dr;
    bottle_eval(&p, y / b->height, &yy, &r, &dr);
    return r;
}

double lava_lathe_silhouette_radius(const lava_theme *theme, double y)
{
    if (!theme || !isfinite(y))
        return 0.0;
    double base_h = sections_height(theme->base, theme->base_count);
    double bottle_h = usable_height(theme->bottle.height) ? theme->bottle.height : 0.0;
    double r = glass_radius_at(theme, y);
    double rb = sections_radius_at(theme->base, theme->base_count, -base_h, y);
    double rc = sections_radius_at(theme->cap, theme->cap_count, bottle_h, y);
    if (rb > r)
        r = rb;
    return rc > r ? rc : r;
}

void lava_lathe_bounds(const lava_theme *theme, double *y_bottom, double *y_top,
                       double *max_radius)
{
    double lo = 0.0, hi = 0.0, rmax = 0.0;
    if (theme) {
        double base_h = sections_height(theme->base, theme->base_count);
        double bottle_h = usable_height(theme->bottle.height) ? theme->bottle.height : 0.0;
        lo = -base_h;
        hi = bottle_h + sections_height(theme->cap, theme->cap_count);
        /* Dense sampling finds the widest point of curved profiles closely enough for
           framing; section ends are sampled exactly so steps are never missed. */
        const int samples = 2048;
        for (int i = 0; i <= samples; i++) {
            double r = lava_lathe_silhouette_radius(theme, lo + (hi - lo) * i / samples);
            if (r > rmax)
                rmax = r;
        }
        for (int k = 0; k < theme->base_count && k < LAVA_THEME_MAX_SECTIONS; k++) {
            if (!usable_height(theme->base[k].height))
                continue;
            double r0 = section_r(&theme->base[k], 0.0), r1 = section_r(&theme->base[k], 1.0);
            rmax = fmax(rmax, fmax(r0, r1));
        }
        for (int k = 0; k < theme->cap_count && k < LAVA_THEME_MAX_SECTIONS; k++) {
            if (!usable_height(theme->cap[k].height))
                continue;
            double r0 = section_r(&theme->cap[k], 0.0), r1 = section_r(&theme->cap[k], 1.0);
            rmax = fmax(rmax, fmax(r0, r1));
        }
        rmax = fmax(rmax, fmax(glass_radius_at(theme, 0.0), glass_radius_at(theme, bottle_h)));
    }
    if (y_bottom)
        *y_bottom = lo;
    if (y_top)
        *y_top = hi;
    if (max_radius)
        *max_radius = rmax;
}
