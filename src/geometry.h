/* Growable triangle lists (lava_geometry, declared in scene.h) shared by the lathe that builds
   the lamp and the surface extractor that builds the wax. */
#ifndef LAVA_GEOMETRY_H
#define LAVA_GEOMETRY_H

#include "scene.h"

/* Empties the lists, keeping their memory for the next frame. */
void lava_geometry_clear(lava_geometry *g);

/* Frees the lists and zeroes g. */
void lava_geometry_free(lava_geometry *g);

/* Makes room for `vertices` more vertices and `indices` more indices. Returns 0 or -1 (out of
   memory, or past the 2^32 limit); on -1 nothing changes. */
int lava_geometry_reserve(lava_geometry *g, uint32_t vertices, uint32_t indices);

/* Appends a vertex (after a successful reserve) and returns its index. */
uint32_t lava_geometry_push_vertex(lava_geometry *g, const float position[3],
                                   const float normal[3], float temperature);

/* Appends one triangle (after a successful reserve). */
void lava_geometry_push_triangle(lava_geometry *g, uint32_t a, uint32_t b, uint32_t c);

#endif
