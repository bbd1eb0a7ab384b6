/* The ray-traced lamp (`--look raytrace`, docs/LOOKS.md "The ray-traced reference"): every
   pixel's paths refracted through the glass and the liquid, scattered in the wax and the
   liquid, lit by the bulb under the glass; too slow for a live view, it is the reference the
   live looks are measured against. CPU only, no GL; threads over tiles; deterministic for a
   seed whatever the thread count. */
#ifndef LAVA_RAYTRACE_H
#define LAVA_RAYTRACE_H

#include <stddef.h>
#include <stdint.h>

#include "lathe.h"
#include "scene.h"
#include "surface.h"
#include "theme.h"

/* Refractive indices the theme does not give: soda-lime glass, and paraffin wax. */
#define LAVA_TRACE_GLASS_INDEX 1.5
#define LAVA_TRACE_WAX_INDEX 1.44
#define LAVA_TRACE_DEFAULT_SAMPLES 64
#define LAVA_TRACE_MAX_SAMPLES 65536

/* The radiance of a ray that leaves the lamp in direction d (unit), linear RGB; NULL in
   lava_trace_scene: the room, a uniform glow of the theme's background colour. */
typedef void lava_trace_environment_fn(void *user, const float d[3], float rgb[3]);

typedef struct lava_trace_scene {
    const lava_theme *theme;             /* bottle, glass, colours, optics, bulb */
    const lava_lamp_geometry *lamp;      /* base, cap and coil are traced as these triangles;
                                            the glass's walls are found by them and then
                                            solved on the theme's radius exactly */
    const lava_geometry *wax;            /* the frame's wax (NULL: none) */
    const lava_surface_fields *fields;   /* the fields of wax's surfaced part, whose hits and
                                            normals come from the field itself; NULL: every
                                            wax triangle is traced as a smooth triangle (a
                                            backend's own meshes) */
    float view[16], projection[16];      /* column-major, as lava_scene's */
    int table;                           /* 1: the table the base stands on */
    double wax_index;                    /* 0: LAVA_TRACE_WAX_INDEX */
    lava_trace_environment_fn *environment;
    void *environment_user;
} lava_trace_scene;

/* Called after each pass with the samples per pixel done so far and the image as it is
   (linear RGB, width * height * 3); returns nonzero to stop there. */
typedef int lava_trace_pass_fn(void *user, int samples_done, const float *rgb);

typedef struct lava_trace_options {
    int width, height;
    int samples;                 /* per pixel, 1..LAVA_TRACE_MAX_SAMPLES */
    int threads;                 /* 0: the machine's online processors */
    uint64_t seed;
    int progress;                /* 1: a progress bar on stderr when the frame takes more than
                                    a few seconds */
    lava_trace_pass_fn *pass;    /* NULL: none */
    void *pass_user;
} lava_trace_options;

/* Renders the scene into rgb (width * height * 3 floats, linear, rows from the top): a
   preview pass of one sample per pixel, then passes doubling the samples until
   opt->samples. Returns 0, or -1 with err set (bad options, out of memory). */
int lava_trace_render(const lava_trace_scene *scene, const lava_trace_options *opt,
                      float *rgb, char *err, size_t n);

/* The linear image as 8-bit sRGB the way the live looks show it: exposed and tone-mapped. */
void lava_trace_to_srgb(const float *rgb, int width, int height, unsigned char *out);

/* Fresnel reflectance of unpolarised light from index n1 into n2 at incidence cosine
   cos_i in [0, 1]: 1 under total internal reflection. The transmitted share is 1 minus it. */
double lava_trace_fresnel(double n1, double n2, double cos_i);

#endif
