/* The ray tracer's light: paths from the eye through the glass (Fresnel reflection or
   refraction at every interface, chosen by its odds), scattered in the liquid and the wax
   (free flights, Henyey-Greenstein turns, the wax's colour as its albedo) with the bulb
   sampled at each scattering along a straight shadow ray (Beer-Lambert through the wax and
   the liquid); the base, the cap and the coil as rough metal, the table as a diffuse disc,
   the room as a glow of the theme's background. Passes of doubling sample counts over tiles
   on threads; every sample's generator is seeded from (seed, pixel, sample), so the image is
   the same whatever the threads. */
#include "raytrace_internal.h"

#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "lavalamp/error.h"
#include "lavalamp/prng.h"

#define TILE 16
#define MAX_DEPTH 64
#define MAX_THREADS 256
#define EPS 1e-3f
#define ROULETTE_DEPTH 6
/* The bulb's light as the theme's light colour times this per 40 W, and the exposure of the
   image: chosen by looking at the default lamp, so that wax by the bulb is bright in its own
   colour without clipping and the liquid over a pool glows (docs/LOOKS.md). */
#define BULB_RADIANCE 60.0
#define EXPOSURE 1.0
/* The liquid scatters a little (its glow over the bulb), mostly forwards. The wax scatters
   a lot, nearly evenly (free paths of a sixth of its light depth): single scattering, the
   bulb's light reaching each scattering through the wax below it by Beer-Lambert at the
   rate of the light the wax passes on (its many scatterings folded in), so that a path
   ends at its first scattering in the wax. */
#define LIQUID_SCATTER 0.04   /* per cm */
#define LIQUID_PHASE_G 0.6
#define WAX_MEAN_FREE_PATHS 6.0
#define WAX_ALBEDO 0.9
#define WAX_DARK_SHARE 0.45
#define WAX_PHASE_G 0.2
#define METAL_ROUGHNESS 0.2
#define TABLE_ALBEDO 0.25
/* The room: its walls glow the theme's background colour, and a soft ceiling light up and
   in front of the lamp (the directions within this cosine of its axis, this bright) shows the
   metal as metal. */
#define ROOM_LIGHT_DIRECTION {-0.35f, 0.8f, 0.5f}
#define ROOM_LIGHT_COS 0.7
#define ROOM_LIGHT_RADIANCE 1.0
/* A sample's light is held under this (a path that finds the bulb through a chain of
   refractions is rare and very bright: without a cap it speckles the image for thousands of
   samples). */
#define SAMPLE_CLAMP 4.0
/* A progress bar once a frame looks like taking longer than this. */
#define PROGRESS_AFTER_SECONDS 3.0

enum { M_AIR, M_GLASS, M_LIQUID, M_WAX };

typedef struct rt_material {
    double index[4];
    double liquid_absorb[3], liquid_scatter, liquid_tint[3], glass_absorb[3];
    double wax_extinction, wax_albedo[3], wax_hot_albedo[3], wax_fall[3], wax_hot_fall[3];
    double bulb_radius, bulb_radiance[3];
    double room[3];
    double table_y, table_radius, table_albedo[3];
    double base[3], cap[3], coil[3];
} rt_material;

typedef struct rt_job {
    rt_world world;
    rt_material m;
    const lava_trace_scene *scene;
    const lava_trace_options *opt;
    double inv_pv[16];
    double *sum;             /* width * height * 3 */
    int from, to;            /* this pass's samples */
    int tiles_x, tiles;
    atomic_int next_tile, tiles_done;
} rt_job;

static double srgb_to_linear(double c)
{
    c = c < 0.0 ? 0.0 : c > 1.0 ? 1.0 : c;
    return c <= 0.04045 ? c / 12.92 : pow((c + 0.055) / 1.055, 2.4);
}

static void linear(const lava_rgb *c, double out[3])
{
    out[0] = srgb_to_linear(c->r);
    out[1] = srgb_to_linear(c->g);
    out[2] = srgb_to_linear(c->b);
}

double lava_trace_fresnel(double n1, double n2, double cos_i)
{
    cos_i = cos_i < 0.0 ? 0.0 : cos_i > 1.0 ? 1.0 : cos_i;
    double eta = n1 / n2, sin_t2 = eta * eta * (1.0 - cos_i * cos_i);
    if (sin_t2 >= 1.0)
        return 1.0;
    double cos_t = sqrt(1.0 - sin_t2);
    double rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t);
    double rp = (n1 * cos_t - n2 * cos_i) / (n1 * cos_t + n2 * cos_i);
    return 0.5 * (rs * rs + rp * rp);
}

static void materials(const lava_trace_scene *sc, rt_material *m)
{
    const lava_theme *t = sc->theme;
    memset(m, 0, sizeof *m);
    m->index[M_AIR] = 1.0;
    m->index[M_GLASS] = LAVA_TRACE_GLASS_INDEX;
    m->index[M_LIQUID] = t->liquid_index >= 1.0 ? t->liquid_index : 1.0;
    m->index[M_WAX] = sc->wax_index >= 1.0 ? sc->wax_index : LAVA_TRACE_WAX_INDEX;
    /* The liquid tints what is behind it liquid_opacity of the way to its colour across the
       bottle's width; the glass likewise across its thickness. */
    double width = 2.0 * (t->bottle.max_radius > 0.0 ? t->bottle.max_radius : 5.0);
    double liquid[3], glass[3], wax[3], wax_hot[3];
    linear(&t->liquid, liquid);
    linear(&t->glass, glass);
    linear(&t->wax, wax);
    linear(&t->wax_hot, wax_hot);
    double th = t->glass_thickness > 0.0 ? t->glass_thickness : 0.1;
    for (int k = 0; k < 3; k++) {
        m->liquid_absorb[k] = -log(fmax(liquid[k], 1e-3)) * t->liquid_opacity / width;
        m->glass_absorb[k] = -log(fmax(glass[k], 1e-3)) * t->glass_opacity / th;
    }
    m->liquid_scatter = t->liquid_opacity > 0.0 ? LIQUID_SCATTER : 0.0;
    /* What the liquid scatters is its dye's colour. */
    for (int k = 0; k < 3; k++)
        m->liquid_tint[k] = liquid[k];
    double depth = t->wax_light_depth > 0.0 ? t->wax_light_depth : 1.0;
    m->wax_extinction = WAX_MEAN_FREE_PATHS / depth;
    /* The light that the wax passes on, scattered many times, falls to 1/e over the
       theme's wax_light_depth in the wax's brightest channel, over WAX_DARK_SHARE of it in
       a channel the wax has none of (a real wax passes some of every colour: the liquid
       over a pool still glows its own colour); its scattering turns light its own colour. */
    double top = fmax(wax[0], fmax(wax[1], wax[2])), top_hot = fmax(wax_hot[0],
                 fmax(wax_hot[1], wax_hot[2]));
    for (int k = 0; k < 3; k++) {
        double share = WAX_DARK_SHARE + (1.0 - WAX_DARK_SHARE) * (top > 0.0 ? wax[k] / top : 0.0);
        double share_hot = WAX_DARK_SHARE +
                           (1.0 - WAX_DARK_SHARE) * (top_hot > 0.0 ? wax_hot[k] / top_hot : 0.0);
        m->wax_fall[k] = 1.0 / (depth * share);
        m->wax_hot_fall[k] = 1.0 / (depth * share_hot);
        m->wax_albedo[k] = top > 0.0 ? WAX_ALBEDO * wax[k] / top : 0.0;
        m->wax_hot_albedo[k] = top_hot > 0.0 ? WAX_ALBEDO * wax_hot[k] / top_hot : 0.0;
    }
    m->bulb_radius = lava_bottle_radius(&t->bottle, 0.0);
    double light[3];
    linear(&t->light, light);
    for (int k = 0; k < 3; k++)
        m->bulb_radiance[k] = light[k] * BULB_RADIANCE * t->bulb_power / 40.0;
    linear(&t->background, m->room);
    m->table_y = -lava_theme_base_height(t);
    m->table_radius = 3.0 * t->bottle.height;
    for (int k = 0; k < 3; k++)
        m->table_albedo[k] = TABLE_ALBEDO;
    linear(&t->base_colour, m->base);
    linear(&t->cap_colour, m->cap);
    linear(&t->coil_colour, m->coil);
}

/* ---- Sampling ------------------------------------------------------------------------------- */

static double uniform(lava_prng *r) { return lava_prng_uniform(r); }

static void basis(const float n[3], float a[3], float b[3])
{
    float s = n[2] >= 0.0f ? 1.0f : -1.0f;
    float e = -1.0f / (s + n[2]), f = n[0] * n[1] * e;
    a[0] = 1.0f + s * n[0] * n[0] * e;
    a[1] = s * f;
    a[2] = -s * n[0];
    b[0] = f;
    b[1] = s + n[1] * n[1] * e;
    b[2] = -n[1];
}

/* A direction about axis at cosine c and azimuth phi. */
static void around(const float axis[3], double c, double phi, float out[3])
{
    float a[3], b[3];
    basis(axis, a, b);
    double s = sqrt(fmax(0.0, 1.0 - c * c));
    for (int k = 0; k < 3; k++)
        out[k] = (float)(s * cos(phi) * a[k] + s * sin(phi) * b[k] + c * axis[k]);
    rt_normalize(out);
}

static double hg_phase(double g, double c)
{
    double d = 1.0 + g * g - 2.0 * g * c;
    return (1.0 - g * g) / (4.0 * M_PI * d * sqrt(d));
}

static void hg_sample(double g, const float d[3], lava_prng *r, float out[3])
{
    double u = uniform(r), c;
    if (fabs(g) < 1e-3) {
        c = 1.0 - 2.0 * u;
    } else {
        double q = (1.0 - g * g) / (1.0 - g + 2.0 * g * u);
        c = (1.0 + g * g - q * q) / (2.0 * g);
    }
    around(d, c < -1.0 ? -1.0 : c > 1.0 ? 1.0 : c, 2.0 * M_PI * uniform(r), out);
}

/* ---- Paths ---------------------------------------------------------------------------------- */

/* The bulb's light reaching p (in the liquid or the wax) and turned towards -d by the
   medium's phase function. */
static void bulb_light(const rt_job *j, const float p[3], const float d[3], int medium,
                       double g, double wax_temperature, lava_prng *r, double out[3])
{
    const rt_material *m = &j->m;
    out[0] = out[1] = out[2] = 0.0;
    if (!(m->bulb_radius > 0.0) || m->bulb_radiance[0] + m->bulb_radiance[1] +
                                   m->bulb_radiance[2] <= 0.0)
        return;
    double rr = m->bulb_radius * sqrt(uniform(r)), phi = 2.0 * M_PI * uniform(r);
    float q[3] = {(float)(rr * cos(phi)), 2.0f * EPS, (float)(rr * sin(phi))};
    float v[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
    float dist = sqrtf(rt_dot(v, v));
    if (!(dist > EPS))
        return;
    for (int k = 0; k < 3; k++)
        v[k] /= dist;
    double cos_l = -v[1];
    if (cos_l <= 0.0)
        return;
    float wax_len;
    if (!rt_shadow(&j->world, p, v, dist - EPS, medium == M_WAX, &wax_len))
        return;
    double liquid_len = fmax(0.0, dist - wax_len);
    double area = M_PI * m->bulb_radius * m->bulb_radius;
    double geometric = cos_l * area / ((double)dist * dist);
    double phase = hg_phase(g, rt_dot(d, v));
    for (int k = 0; k < 3; k++) {
        double fall = (1.0 - wax_temperature) * m->wax_fall[k] +
                      wax_temperature * m->wax_hot_fall[k];
        double tr = exp(-fall * wax_len - (m->liquid_absorb[k] + m->liquid_scatter) * liquid_len);
        out[k] = m->bulb_radiance[k] * geometric * phase * tr;
    }
}

/* Reflects or refracts d at a surface of normal n (either way round) from index n1 into
   n2; returns 1 when it went through. */
static int dielectric(float d[3], const float n[3], double n1, double n2, lava_prng *r,
                      float facing[3])
{
    float nf[3] = {n[0], n[1], n[2]};
    if (rt_dot(d, nf) > 0.0f)
        for (int k = 0; k < 3; k++)
            nf[k] = -nf[k];
    memcpy(facing, nf, sizeof nf);
    double cos_i = -rt_dot(d, nf);
    double fr = lava_trace_fresnel(n1, n2, cos_i);
    if (uniform(r) < fr) {
        for (int k = 0; k < 3; k++)
            d[k] = (float)(d[k] + 2.0 * cos_i * nf[k]);
        rt_normalize(d);
        return 0;
    }
    double eta = n1 / n2, cos_t = sqrt(fmax(0.0, 1.0 - eta * eta * (1.0 - cos_i * cos_i)));
    for (int k = 0; k < 3; k++)
        d[k] = (float)(eta * d[k] + (eta * cos_i - cos_t) * nf[k]);
    rt_normalize(d);
    return 1;
}

static void room(const rt_job *j, const float d[3], double out[3])
{
    const lava_trace_scene *sc = j->scene;
    if (sc->environment) {
        float c[3];
        sc->environment(sc->environment_user, d, c);
        for (int k = 0; k < 3; k++)
            out[k] = c[k];
        return;
    }
    float light[3] = ROOM_LIGHT_DIRECTION;
    rt_normalize(light);
    double lit = rt_dot(d, light) > ROOM_LIGHT_COS ? ROOM_LIGHT_RADIANCE : 0.0;
    for (int k = 0; k < 3; k++)
        out[k] = j->m.room[k] + lit;
}

static void trace_path(const rt_job *j, float o[3], float d[3], lava_prng *r, double out[3])
{
    const rt_material *m = &j->m;
    double T[3] = {1.0, 1.0, 1.0};
    out[0] = out[1] = out[2] = 0.0;
    int medium = M_AIR, bulb_sampled = 0;
    rt_skip skip = {-1, 0, 0.0f, 0}, *crossed = NULL;
    double wax_temperature = 0.0;
    for (int depth = 0; depth < MAX_DEPTH; depth++) {
        rt_hit h;
        int hit = rt_intersect(&j->world, o, d, EPS, 1e5f, crossed, &h);
        crossed = NULL;
        float seg = hit ? h.t : INFINITY;
        int on_table = 0;
        if (medium == M_AIR && j->scene->table && d[1] < 0.0f && o[1] > m->table_y) {
            float tt = (float)((m->table_y - o[1]) / d[1]);
            float x = o[0] + tt * d[0], z = o[2] + tt * d[2];
            if (tt < seg && x * x + z * z < m->table_radius * m->table_radius) {
                seg = tt;
                on_table = 1;
            }
        }
        /* The liquid scatters little, so whether one path scatters in it is a coin with long
           odds: the bulb's light it scatters once towards the eye is taken at a point drawn
           along every crossing (weighted by the odds of scattering on it), and the free
           flight below only decides where the path goes on. */
        if (medium == M_LIQUID && m->liquid_scatter > 0.0 && isfinite(seg)) {
            double sigma = m->liquid_scatter, odds = 1.0 - exp(-sigma * seg);
            double s = -log(1.0 - uniform(r) * odds) / sigma;
            float p[3] = {o[0] + (float)s * d[0], o[1] + (float)s * d[1], o[2] + (float)s * d[2]};
            double light[3];
            bulb_light(j, p, d, M_LIQUID, LIQUID_PHASE_G, 0.0, r, light);
            for (int k = 0; k < 3; k++)
                out[k] += T[k] * odds * exp(-m->liquid_absorb[k] * s) * m->liquid_tint[k] *
                          light[k];
        }
        /* Through a medium: a free flight may end in it first. */
        if (medium == M_LIQUID || medium == M_WAX) {
            double sigma = medium == M_WAX ? m->wax_extinction : m->liquid_scatter;
            double s = sigma > 0.0 ? -log(1.0 - uniform(r)) / sigma : INFINITY;
            double run = s < seg ? s : seg;
            if (medium == M_LIQUID)
                for (int k = 0; k < 3; k++)
                    T[k] *= exp(-m->liquid_absorb[k] * run) * (s < seg ? m->liquid_tint[k] : 1.0);
            if (s < seg) {
                float p[3] = {o[0] + (float)s * d[0], o[1] + (float)s * d[1],
                              o[2] + (float)s * d[2]};
                double g = medium == M_WAX ? WAX_PHASE_G : LIQUID_PHASE_G;
                if (medium == M_WAX)
                    for (int k = 0; k < 3; k++)
                        T[k] *= (1.0 - wax_temperature) * m->wax_albedo[k] +
                                wax_temperature * m->wax_hot_albedo[k];
                if (medium == M_WAX) {
                    double light[3];
                    bulb_light(j, p, d, medium, g, wax_temperature, r, light);
                    for (int k = 0; k < 3; k++)
                        out[k] += T[k] * light[k];
                    return; /* the rest of the wax's scattering is in its fall */
                }
                bulb_sampled = 1; /* the crossing's own sample took the bulb's light here */
                float nd[3];
                hg_sample(g, d, r, nd);
                memcpy(o, p, sizeof p);
                memcpy(d, nd, sizeof nd);
                goto roulette;
            }
        } else if (medium == M_GLASS && isfinite(seg)) {
            for (int k = 0; k < 3; k++)
                T[k] *= exp(-m->glass_absorb[k] * seg);
        }
        if (on_table) {
            float p[3] = {o[0] + seg * d[0], m->table_y + EPS, o[2] + seg * d[2]};
            const float up[3] = {0.0f, 1.0f, 0.0f};
            for (int k = 0; k < 3; k++)
                T[k] *= m->table_albedo[k];
            float nd[3];
            around(up, sqrt(uniform(r)), 2.0 * M_PI * uniform(r), nd);
            memcpy(o, p, sizeof p);
            memcpy(d, nd, sizeof nd);
            bulb_sampled = 0;
            goto roulette;
        }
        if (!hit) {
            double env[3];
            room(j, d, env);
            for (int k = 0; k < 3; k++)
                out[k] += T[k] * env[k];
            return;
        }
        {
            float facing[3];
            int entering = rt_dot(d, h.n) < 0.0f, inside = medium, outside = medium;
            switch (h.kind) {
            case RT_GLASS_OUTER:
                outside = M_AIR;
                inside = M_GLASS;
                break;
            case RT_GLASS_INNER:
                outside = M_GLASS;
                if (entering) {
                    float q[3] = {h.p[0] - 4.0f * EPS * h.n[0], h.p[1] - 4.0f * EPS * h.n[1],
                                  h.p[2] - 4.0f * EPS * h.n[2]};
                    inside = rt_inside_wax(&j->world, q) ? M_WAX : M_LIQUID;
                } else {
                    inside = medium == M_WAX ? M_WAX : M_LIQUID;
                }
                break;
            case RT_WAX:
                outside = M_LIQUID;
                inside = M_WAX;
                if (entering)
                    wax_temperature = h.temperature;
                break;
            default: {
                /* The base's top inside the bottle is the bulb shining through. */
                double rho = sqrt(h.p[0] * h.p[0] + h.p[2] * h.p[2]);
                if (h.kind == RT_BASE && fabsf(h.p[1]) < 0.05f && rho < m->bulb_radius &&
                    h.n[1] > 0.5f) {
                    if (!bulb_sampled)
                        for (int k = 0; k < 3; k++)
                            out[k] += T[k] * m->bulb_radiance[k];
                    return;
                }
                const double *albedo = h.kind == RT_BASE ? m->base : h.kind == RT_CAP ? m->cap
                                                                                      : m->coil;
                float nf[3] = {h.n[0], h.n[1], h.n[2]};
                if (!entering)
                    for (int k = 0; k < 3; k++)
                        nf[k] = -nf[k];
                float mirror[3], nd[3];
                float c = -rt_dot(d, nf);
                for (int k = 0; k < 3; k++)
                    mirror[k] = d[k] + 2.0f * c * nf[k];
                rt_normalize(mirror);
                /* Rough metal: the mirror direction spread over a cone. */
                double spread = 1.0 - METAL_ROUGHNESS * uniform(r);
                around(mirror, spread, 2.0 * M_PI * uniform(r), nd);
                if (rt_dot(nd, nf) <= 0.0f)
                    memcpy(nd, mirror, sizeof nd);
                for (int k = 0; k < 3; k++) {
                    T[k] *= albedo[k];
                    o[k] = h.p[k] + EPS * nf[k];
                }
                memcpy(d, nd, sizeof nd);
                bulb_sampled = 0;
                goto roulette;
            }
            }
            int from = entering ? outside : inside, to = entering ? inside : outside;
            int through = dielectric(d, h.n, m->index[from], m->index[to], r, facing);
            medium = through ? to : from;
            /* The surface's triangles lie inside or outside it by up to its gap: a ray that
               went through may meet them the same way through just after, a reflected one
               the other way. */
            skip = (rt_skip){h.kind, h.group, 2.0f * h.gap, through ? entering : !entering};
            crossed = &skip;
            float side = through ? -1.0f : 1.0f;
            for (int k = 0; k < 3; k++)
                o[k] = h.p[k] + side * EPS * facing[k];
            /* An interface is no scattering: the bulb seen through it is still the bulb. */
        }
    roulette:
        if (depth >= ROULETTE_DEPTH) {
            double keep = fmax(T[0], fmax(T[1], T[2]));
            if (keep < 1.0) {
                if (uniform(r) >= keep)
                    return;
                for (int k = 0; k < 3; k++)
                    T[k] /= keep;
            }
        }
    }
}

/* ---- Camera, tiles, threads ----------------------------------------------------------------- */

static int invert4(const double m[16], double inv[16])
{
    double a[16];
    a[0] = m[5] * m[10] * m[15] - m[5] * m[11] * m[14] - m[9] * m[6] * m[15] +
           m[9] * m[7] * m[14] + m[13] * m[6] * m[11] - m[13] * m[7] * m[10];
    a[4] = -m[4] * m[10] * m[15] + m[4] * m[11] * m[14] + m[8] * m[6] * m[15] -
           m[8] * m[7] * m[14] - m[12] * m[6] * m[11] + m[12] * m[7] * m[10];
    a[8] = m[4] * m[9] * m[15] - m[4] * m[11] * m[13] - m[8] * m[5] * m[15] +
           m[8] * m[7] * m[13] + m[12] * m[5] * m[11] - m[12] * m[7] * m[9];
    a[12] = -m[4] * m[9] * m[14] + m[4] * m[10] * m[13] + m[8] * m[5] * m[14] -
            m[8] * m[6] * m[13] - m[12] * m[5] * m[10] + m[12] * m[6] * m[9];
    a[1] = -m[1] * m[10] * m[15] + m[1] * m[11] * m[14] + m[9] * m[2] * m[15] -
           m[9] * m[3] * m[14] - m[13] * m[2] * m[11] + m[13] * m[3] * m[10];
    a[5] = m[0] * m[10] * m[15] - m[0] * m[11] * m[14] - m[8] * m[2] * m[15] +
           m[8] * m[3] * m[14] + m[12] * m[2] * m[11] - m[12] * m[3] * m[10];
    a[9] = -m[0] * m[9] * m[15] + m[0] * m[11] * m[13] + m[8] * m[1] * m[15] -
           m[8] * m[3] * m[13] - m[12] * m[1] * m[11] + m[12] * m[3] * m[9];
    a[13] = m[0] * m[9] * m[14] - m[0] * m[10] * m[13] - m[8] * m[1] * m[14] +
            m[8] * m[2] * m[13] + m[12] * m[1] * m[10] - m[12] * m[2] * m[9];
    a[2] = m[1] * m[6] * m[15] - m[1] * m[7] * m[14] - m[5] * m[2] * m[15] +
           m[5] * m[3] * m[14] + m[13] * m[2] * m[7] - m[13] * m[3] * m[6];
    a[6] = -m[0] * m[6] * m[15] + m[0] * m[7] * m[14] + m[4] * m[2] * m[15] -
           m[4] * m[3] * m[14] - m[12] * m[2] * m[7] + m[12] * m[3] * m[6];
    a[10] = m[0] * m[5] * m[15] - m[0] * m[7] * m[13] - m[4] * m[1] * m[15] +
            m[4] * m[3] * m[13] + m[12] * m[1] * m[7] - m[12] * m[3] * m[5];
    a[14] = -m[0] * m[5] * m[14] + m[0] * m[6] * m[13] + m[4] * m[1] * m[14] -
            m[4] * m[2] * m[13] - m[12] * m[1] * m[6] + m[12] * m[2] * m[5];
    a[3] = -m[1] * m[6] * m[11] + m[1] * m[7] * m[10] + m[5] * m[2] * m[11] -
           m[5] * m[3] * m[10] - m[9] * m[2] * m[7] + m[9] * m[3] * m[6];
    a[7] = m[0] * m[6] * m[11] - m[0] * m[7] * m[10] - m[4] * m[2] * m[11] +
           m[4] * m[3] * m[10] + m[8] * m[2] * m[7] - m[8] * m[3] * m[6];
    a[11] = -m[0] * m[5] * m[11] + m[0] * m[7] * m[9] + m[4] * m[1] * m[11] -
            m[4] * m[3] * m[9] - m[8] * m[1] * m[7] + m[8] * m[3] * m[5];
    a[15] = m[0] * m[5] * m[10] - m[0] * m[6] * m[9] - m[4] * m[1] * m[10] +
            m[4] * m[2] * m[9] + m[8] * m[1] * m[6] - m[8] * m[2] * m[5];
    double det = m[0] * a[0] + m[1] * a[4] + m[2] * a[8] + m[3] * a[12];
    if (!(fabs(det) > 1e-300) || !isfinite(det))
        return -1;
    for (int i = 0; i < 16; i++)
        inv[i] = a[i] / det;
    return 0;
}

static void unproject(const double inv[16], double x, double y, double z, double out[3])
{
    double v[4];
    for (int r = 0; r < 4; r++)
        v[r] = inv[r] * x + inv[4 + r] * y + inv[8 + r] * z + inv[12 + r];
    for (int k = 0; k < 3; k++)
        out[k] = v[k] / v[3];
}

static void trace_pixel(rt_job *j, int px, int py)
{
    const int w = j->opt->width, h = j->opt->height;
    double *acc = &j->sum[((size_t)py * w + px) * 3];
    for (int s = j->from; s < j->to; s++) {
        uint64_t key = j->opt->seed * 0x9E3779B97F4A7C15ull ^ ((uint64_t)py * w + px) << 20 ^
                       (uint64_t)s;
        lava_prng r;
        lava_prng_seed(&r, key);
        double x = 2.0 * (px + uniform(&r)) / w - 1.0, y = 1.0 - 2.0 * (py + uniform(&r)) / h;
        double a[3], b[3];
        unproject(j->inv_pv, x, y, -1.0, a);
        unproject(j->inv_pv, x, y, 1.0, b);
        float o[3] = {(float)a[0], (float)a[1], (float)a[2]};
        float d[3] = {(float)(b[0] - a[0]), (float)(b[1] - a[1]), (float)(b[2] - a[2])};
        rt_normalize(d);
        double L[3];
        trace_path(j, o, d, &r, L);
        if (isfinite(L[0]) && isfinite(L[1]) && isfinite(L[2]))
            for (int k = 0; k < 3; k++)
                acc[k] += L[k] < SAMPLE_CLAMP ? L[k] : SAMPLE_CLAMP;
    }
}

/* Traces the pass's next tile not yet taken; 0 when every tile is taken. */
static int trace_next_tile(rt_job *j)
{
    int t = atomic_fetch_add(&j->next_tile, 1);
    if (t >= j->tiles)
        return 0;
    const int w = j->opt->width, h = j->opt->height;
    int x0 = (t % j->tiles_x) * TILE, y0 = (t / j->tiles_x) * TILE;
    for (int y = y0; y < y0 + TILE && y < h; y++)
        for (int x = x0; x < x0 + TILE && x < w; x++)
            trace_pixel(j, x, y);
    atomic_fetch_add(&j->tiles_done, 1);
    return 1;
}

static void *worker(void *arg)
{
    while (trace_next_tile(arg))
        ;
    return NULL;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* On a terminal the bar is redrawn in place at most every PROGRESS_EVERY seconds; into a
   file or a pipe it is a line at each quarter. */
#define PROGRESS_EVERY 0.25

typedef struct progress {
    int shown, tty, quarter;
    double last;
} progress;

static void progress_bar(progress *pr, double fraction, double left, double now)
{
    int quarter = (int)(fraction * 4.0);
    if (pr->tty ? pr->shown && now - pr->last < PROGRESS_EVERY && fraction < 1.0
                : pr->shown && quarter <= pr->quarter)
        return;
    pr->shown = 1;
    pr->last = now;
    pr->quarter = quarter;
    const int width = 30;
    int filled = (int)(fraction * width + 0.5);
    char bar[64];
    for (int i = 0; i < width; i++)
        bar[i] = i < filled ? '#' : '.';
    bar[width] = '\0';
    fprintf(stderr, "%slavalamp: ray tracing [%s] %3.0f%%, %.0f s left%s", pr->tty ? "\r" : "",
            bar, 100.0 * fraction, left > 0.0 ? left : 0.0, pr->tty ? "  " : "\n");
    fflush(stderr);
}

int lava_trace_render(const lava_trace_scene *scene, const lava_trace_options *opt,
                      float *rgb, char *err, size_t n)
{
    if (!scene || !scene->theme || !opt || !rgb)
        return lava_fail(err, n, "ray tracer: no scene");
    if (opt->width < 1 || opt->height < 1 || opt->width > 16384 || opt->height > 16384)
        return lava_fail(err, n, "ray tracer: image %dx%d is outside 1x1..16384x16384",
                         opt->width, opt->height);
    if (opt->samples < 1 || opt->samples > LAVA_TRACE_MAX_SAMPLES)
        return lava_fail(err, n, "ray tracer: %d samples a pixel is outside 1..%d", opt->samples,
                         LAVA_TRACE_MAX_SAMPLES);
    rt_job *j = calloc(1, sizeof *j);
    if (!j)
        return lava_fail(err, n, "ray tracer: out of memory");
    j->scene = scene;
    j->opt = opt;
    materials(scene, &j->m);
    double pv[16], p[16], v[16];
    for (int i = 0; i < 16; i++) {
        p[i] = scene->projection[i];
        v[i] = scene->view[i];
    }
    for (int c = 0; c < 4; c++)
        for (int r = 0; r < 4; r++) {
            double s = 0.0;
            for (int k = 0; k < 4; k++)
                s += p[k * 4 + r] * v[c * 4 + k];
            pv[c * 4 + r] = s;
        }
    int status = 0;
    size_t pixels = (size_t)opt->width * opt->height;
    if (invert4(pv, j->inv_pv) != 0) {
        status = lava_fail(err, n, "ray tracer: the camera's matrices cannot be inverted");
    } else if (rt_world_build(&j->world, scene) != 0 ||
               !(j->sum = calloc(pixels * 3, sizeof *j->sum))) {
        status = lava_fail(err, n, "ray tracer: out of memory for the scene");
    }
    int threads = opt->threads > 0 ? opt->threads : (int)sysconf(_SC_NPROCESSORS_ONLN);
    threads = threads < 1 ? 1 : threads > MAX_THREADS ? MAX_THREADS : threads;
    j->tiles_x = (opt->width + TILE - 1) / TILE;
    j->tiles = j->tiles_x * ((opt->height + TILE - 1) / TILE);
    double began = now_seconds();
    progress pr = {0, isatty(STDERR_FILENO), -1, 0.0};
    for (int done = 0; status == 0 && done < opt->samples;) {
        int next = done == 0 ? 1 : done * 2;
        next = next > opt->samples ? opt->samples : next;
        j->from = done;
        j->to = next;
        atomic_store(&j->next_tile, 0);
        atomic_store(&j->tiles_done, 0);
        pthread_t tid[MAX_THREADS];
        int started = 0;
        for (int t = 1; t < threads; t++) {
            if (pthread_create(&tid[started], NULL, worker, j) != 0)
                break;
            started++;
        }
        /* This thread works too, and draws the bar between its tiles once the frame looks
           slow: the samples so far foretell the rest. */
        while (trace_next_tile(j)) {
            double now = now_seconds(), spent = now - began;
            double share = (done + (next - done) * (double)atomic_load(&j->tiles_done) / j->tiles) /
                           opt->samples;
            if (opt->progress && share > 0.0 && (pr.shown || spent / share > PROGRESS_AFTER_SECONDS))
                progress_bar(&pr, share, spent / share - spent, now);
        }
        for (int t = 0; t < started; t++)
            pthread_join(tid[t], NULL);
        done = next;
        for (size_t i = 0; i < pixels * 3; i++)
            rgb[i] = (float)(j->sum[i] / done);
        if (opt->pass && opt->pass(opt->pass_user, done, rgb) != 0)
            break;
    }
    if (pr.shown && pr.tty)
        fprintf(stderr, "\n");
    rt_world_free(&j->world);
    free(j->sum);
    free(j);
    return status;
}

static unsigned char encode(double c)
{
    c = 1.0 - exp(-EXPOSURE * (c > 0.0 ? c : 0.0));
    c = c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
    long v = lround(c * 255.0);
    return (unsigned char)(v < 0 ? 0 : v > 255 ? 255 : v);
}

void lava_trace_to_srgb(const float *rgb, int width, int height, unsigned char *out)
{
    size_t n = (size_t)width * height * 3;
    for (size_t i = 0; i < n; i++)
        out[i] = encode(rgb[i]);
}
