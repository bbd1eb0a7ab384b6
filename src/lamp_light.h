/* What the bulb's light does in the lamp, from the wax as drawn: how much of it reaches each
   part of the bottle past the wax (the wax's own shadow and glow, the liquid's shadow) and
   how much the lamp gives off into the room. Works on the wax's triangles, so every backend
   gets it alike; knows no GL (the renderer uploads the grid as a texture). */
#ifndef LAVA_LAMP_LIGHT_H
#define LAVA_LAMP_LIGHT_H

#include <stddef.h>
#include <stdint.h>

#include "scene.h"

/* The grid's cells across (x and z) and up the bottle: coarse, because the light is soft
   (the bulb is wide and the wax scatters), and cheap to build and sample every frame. */
#define LAVA_LIGHT_ACROSS 16
#define LAVA_LIGHT_UP 40

/* Vertical sight lines per cell side when the wax is measured: 2 keeps the light from
   stepping as a blob's edge crosses a cell. */
#define LAVA_LIGHT_RAYS_PER_CELL 2

/* exp(-depth) is read from a table over [0, RANGE), STEPS entries a unit. */
#define LAVA_LIGHT_EXP_RANGE 16
#define LAVA_LIGHT_EXP_STEPS 64

typedef struct lava_lamp_light {
    /* The box the grid spans (world cm): the bottle's inside, x and z across, y up. */
    float lo[3], hi[3];
    /* Share of the bulb's light that reaches each cell's centre past the wax, 0..255 for
       0..1; index (z * UP + y) * ACROSS + x, so x, y, z are a 3D texture's s, t, r. */
    unsigned char transmission[LAVA_LIGHT_UP * LAVA_LIGHT_ACROSS * LAVA_LIGHT_ACROSS];
    /* The lamp's light into the room as a share of the bare bulb's (1 with no wax in the
       way): the liquid's glow, weighted as it falls off with height, past the wax. */
    float output;
    /* The wax's share of the bottle's volume as measured (0..1). */
    float wax_share;
    /* Incremented by every build, so a renderer uploads each grid once. */
    unsigned serial;

    /* Scratch, grown only: the sight lines' crossings of the wax surface as found and sorted
       by line, each line's first, the cells' wax and then optical depth. */
    struct lava_light_crossing *found, *crossing;
    size_t found_count, found_cap, crossing_cap;
    uint32_t *ray_start;
    float *occupancy;
    float exp_table[LAVA_LIGHT_EXP_RANGE * LAVA_LIGHT_EXP_STEPS + 1];   /* exp(-d) */
    int exp_ready;
} lava_lamp_light;

/* Builds the light for `wax` (NULL or empty: the bare bulb) in `bottle`, with the bulb at
   `bulb` (below the glass), the wax's light falling to 1/e over `light_depth` cm of it.
   Returns 0, or -1 out of memory (l is then the bare bulb's light). */
int lava_lamp_light_build(lava_lamp_light *l, const lava_geometry *wax, const lava_bottle *bottle,
                          const float bulb[3], double light_depth);

/* The transmission at world point p, trilinear over the cells' centres, 0..1 (clamped to
   the grid's edges). Inline: the renderer's module samples it too. */
static inline float lava_lamp_light_at(const lava_lamp_light *l, const float p[3])
{
    float f[3];
    const int n[3] = { LAVA_LIGHT_ACROSS, LAVA_LIGHT_UP, LAVA_LIGHT_ACROSS };
    int i0[3], i1[3];
    for (int k = 0; k < 3; k++) {
        float span = l->hi[k] - l->lo[k];
        float v = span > 0.0f ? (p[k] - l->lo[k]) / span * (float)n[k] - 0.5f : 0.0f;
        float top = (float)(n[k] - 1);
        v = v < 0.0f ? 0.0f : v > top ? top : v;
        i0[k] = (int)v;
        i1[k] = i0[k] < n[k] - 1 ? i0[k] + 1 : i0[k];
        f[k] = v - (float)i0[k];
    }
    float sum = 0.0f;
    for (int c = 0; c < 8; c++) {
        int x = (c & 1) ? i1[0] : i0[0], y = (c & 2) ? i1[1] : i0[1], z = (c & 4) ? i1[2] : i0[2];
        float w = ((c & 1) ? f[0] : 1.0f - f[0]) * ((c & 2) ? f[1] : 1.0f - f[1]) *
                  ((c & 4) ? f[2] : 1.0f - f[2]);
        sum += w * (float)l->transmission[((size_t)z * LAVA_LIGHT_UP + (size_t)y) *
                                          LAVA_LIGHT_ACROSS + (size_t)x];
    }
    return sum / 255.0f;
}

/* Frees the scratch and zeroes l. */
void lava_lamp_light_free(lava_lamp_light *l);

#endif
