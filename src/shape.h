/* Measures of a blob's closed triangle mesh: its volume, the ellipsoid with its second
   moments, how far its surface strays from that ellipsoid (smoothness), its extents, how
   deep it presses into another. The benchmark's and the tests' view of what the wax looks
   like. */
#ifndef LAVA_SHAPE_H
#define LAVA_SHAPE_H

#include <stdint.h>
#include "lavalamp/backend.h"

typedef struct lava_shape {
    double volume;       /* cm^3 (divergence theorem: a closed, outward-wound mesh) */
    double centre[3];    /* centroid of the enclosed volume, cm */
    double axes[3];      /* semi-axes of the solid ellipsoid with the same second moments
                            (J = V a^2 / 5 along each), largest first, cm */
    double axis[3][3];   /* their unit directions */
    double mean_radius;  /* cube root of the axes' product, cm */
    double rms;          /* area-weighted RMS distance of the vertices from that ellipsoid,
                            along the ray from its centre, cm */
    double height;       /* extent along y, cm */
    double width;        /* the larger of the extents along x and z, cm */
} lava_shape;

/* Labels each triangle of idx (index_count / 3 of them) with its connected piece (triangles
   sharing a vertex), 0..count-1, in order of first appearance; vertex_scratch holds
   2 * vertex_count entries (indices must be below it). Returns the number of pieces. */
uint32_t lava_shape_pieces(const uint32_t *idx, uint32_t index_count, uint32_t vertex_count,
                           uint32_t *triangle_piece, uint32_t *vertex_scratch);

/* Measures the triangles of idx whose label (triangle_piece, NULL: all) is `piece`. Returns
   0, or -1 when they enclose no volume (then *out is zeroed). */
int lava_shape_measure(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                       const uint32_t *triangle_piece, uint32_t piece, lava_shape *out);

/* Squared distance from p to the triangle (a, b, c) (Ericson, Real-Time Collision Detection,
   5.1.5: the closest point by the Voronoi region p falls in). */
double lava_shape_triangle_distance2(const double p[3], const double a[3], const double b[3],
                                     const double c[3]);

/* How deep two labelled pieces (closed, outward-wound meshes) press into each other: the
   largest distance from a vertex of one, inside the other's mesh, to the other's nearest
   triangle, cm; 0 when no vertex of either lies inside the other. Only vertices in the
   overlap of the two bounding boxes can be inside, so only those are tested (inside: an odd
   count of crossings along two tilted rays, both). NAN when out of memory. */
double lava_shape_contact_depth(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                                const uint32_t *triangle_piece, uint32_t a, uint32_t b);

#endif
