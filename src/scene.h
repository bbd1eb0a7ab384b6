/* A frame's scene as the renderer sees it: lamp geometry, colours, camera, wax triangles and
   diagnostics. Built by the core from the theme and the backend's frame; knows no GL. */
#ifndef LAVA_SCENE_H
#define LAVA_SCENE_H

#include <stdint.h>
#include "lavalamp/backend.h"
#include "theme.h"

/* A growable indexed triangle list (counter-clockwise seen from outside). */
typedef struct lava_geometry {
    lava_vertex *vertices;
    uint32_t vertex_count, vertex_capacity;
    uint32_t *indices;
    uint32_t index_count, index_capacity;
} lava_geometry;

/* How much of the lamp's light the renderer models, cheapest first (docs/LOOKS.md). */
typedef enum lava_look {
    LAVA_LOOK_PLAIN = 0,  /* a fixed light: the same liquid glow and table light whatever the
                             wax does, the glass without its lens */
    LAVA_LOOK_LIT = 1,    /* the bulb's light past the wax (lamp_light): wax that glows where
                             it is thin or near the bulb and is dark inside a thick pool, the
                             light on the table following the wax; the bottle a lens across */
    LAVA_LOOK_FULL = 2,   /* and the liquid's glow in the wax's shadow, and bloom */
    LAVA_LOOK_COUNT
} lava_look;

/* A look's effects that can be left out of it (lava_scene.effects_off, `--look full-bloom`):
   each is costed on its own by the bench (docs/LOOKS.md). */
enum {
    LAVA_EFFECT_LENS = 1,     /* lit, full: the bottle a lens */
    LAVA_EFFECT_ROOM = 2,     /* lit, full: the table and the room lit as the wax lets through */
    LAVA_EFFECT_LIQUID = 4,   /* full: the liquid's glow in the wax's shadow */
    LAVA_EFFECT_BLOOM = 8,    /* full: light scattered about the bright parts */
    LAVA_EFFECT_COUNT = 4
};

struct lava_lamp_light;

typedef struct lava_scene {
    /* Lamp, rebuilt only when the theme changes: lamp_serial then increases, so the
       renderer re-uploads these only then. */
    unsigned lamp_serial;
    const lava_geometry *base;     /* base sections, lathed */
    const lava_geometry *cap;      /* cap sections, lathed */
    const lava_geometry *glass;    /* outer surface of the glass */
    const lava_geometry *liquid;   /* inner surface of the glass = the liquid's boundary */
    const lava_geometry *coil;     /* the coil in the liquid; NULL or empty: none */
    float table_y;                 /* height of the table the base stands on, cm */
    float table_radius;            /* how far the table reaches, cm */

    lava_rgb wax, wax_hot, liquid_colour, glass_colour, base_colour, cap_colour, background;
    lava_rgb coil_colour;
    lava_rgb light;                /* bulb light colour */
    float light_position[3];       /* bulb, cm (inside the base, below the glass) */
    float light_power;             /* 0..1, brightness of the glow */
    float glass_opacity, liquid_opacity;
    lava_bottle bottle;            /* the glass's inside, for the lens */
    float liquid_index;            /* the liquid's refractive index */

    lava_look look;
    unsigned effects_off;          /* LAVA_EFFECT_* left out of the look */
    /* The bulb's light past the wax this frame (LAVA_LOOK_LIT; NULL draws the plain look). */
    const struct lava_lamp_light *lamp_light;

    /* Camera: column-major 4x4 matrices, eye position in world cm. */
    float view[16], projection[16];
    float eye[3];

    /* Wax this frame, all blobs in one triangle list; NULL or empty when none is drawn. */
    const lava_geometry *wax_mesh;
    /* Pixels on screen one cell of the surface grid that made wax_mesh spans; 0 when not
       known (a backend's own meshes, whose triangles may be large). */
    float wax_cell_pixels;

    /* Diagnostic overlays (drawn when non-empty), depth-tested against the lamp. */
    const lava_diag_point *points; uint32_t point_count;
    const lava_diag_line *lines;   uint32_t line_count;
    const lava_diag_box *boxes;    uint32_t box_count;

    /* Lines of text in the top-left corner (the fps counter, a notice), or NULL. */
    const char *overlay_text;
    /* 1: the text is a menu: on a dark panel in the middle of the image, not the corner.
       overlay_scale: pixels a font pixel (made smaller until the text fits); 0: the
       renderer's own, from the image's size. */
    int overlay_panel;
    int overlay_scale;

    /* 1: clear to transparent black and draw no table, so that the image's alpha is the
       lamp's coverage (premultiplied): the widget over the desktop. */
    int transparent;
} lava_scene;

/* The renderer's stages of one frame, in the order it draws them: what `--fps` times. */
typedef enum lava_draw_stage {
    LAVA_STAGE_LAMP,        /* the lamp around the wax: its cache (drawn again only when the
                               view changed) and the room's light */
    LAVA_STAGE_CACHE_COPY,  /* the cached lamp put back where the last frame drew */
    LAVA_STAGE_LIGHT,       /* the light in the liquid (the lit look) */
    LAVA_STAGE_WAX,
    LAVA_STAGE_GLASS,       /* the near glass over the wax */
    LAVA_STAGE_EFFECTS,     /* bloom */
    LAVA_STAGE_OVERLAY,     /* diagnostics and text */
    LAVA_STAGE_COPY_OUT,    /* the finished image into the window or the buffer */
    LAVA_STAGE_COUNT
} lava_draw_stage;
/* Their names, in that order, as `--fps` prints them and the bench reads them back. */
#define LAVA_DRAW_STAGE_NAMES \
    "lamp", "cache copy", "light", "wax", "glass", "effects", "overlay", "copy out"

#endif
