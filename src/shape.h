/* Measures of a blob's closed triangle mesh: its volume, the ellipsoid with its second
   moments, how far its surface strays from that ellipsoid (smoothness), its extents, how
   deep it presses into another; and the same for a flat blob's outline. The benchmark's and
   the tests' view of what the wax looks like. */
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

/* A flat piece seen square-on: its outline where the plane z = z0 cuts it (a 2D backend's
   slab of wax, whose widest outline by symmetry is its cut at z = 0). */
typedef struct lava_outline {
    double area;         /* cm^2 the outline encloses */
    double centre[2];    /* centroid of that area (x, y), cm */
    double axes[2];      /* semi-axes of the solid ellipse with the same second moments
                            (J = A a^2 / 4 along each), largest first, cm */
    double axis[2][2];   /* their unit directions */
    double mean_radius;  /* sqrt of the axes' product, cm */
    double rms;          /* length-weighted RMS distance of the outline from that ellipse,
                            along the ray from its centre, cm */
    double height;       /* extent along y, cm */
    double width;        /* extent along x, cm */
} lava_outline;

/* Cuts the labelled triangles (triangle_piece NULL: all piece 0) with the plane z = z0:
   writes one segment (x0, y0, x1, y1) per triangle that crosses it into segments (room for
   index_count / 3) and its piece into segment_piece, each running counter-clockwise seen
   from +z around the area it bounds. Returns the count. */
uint32_t lava_shape_section(const lava_vertex *v, const uint32_t *idx, uint32_t index_count,
                            const uint32_t *triangle_piece, double z0, float *segments,
                            uint32_t *segment_piece);

/* Measures the segments labelled `piece` (segment_piece NULL: all) as one outline. Returns
   0, or -1 when they enclose no area (then *out is zeroed). */
int lava_outline_measure(const float *segments, const uint32_t *segment_piece, uint32_t count,
                         uint32_t piece, lava_outline *out);

/* lava_shape_contact_depth for two outlines of the labelled segments (segment_piece not
   NULL): the largest distance from a point of one inside the other to the other's outline,
   cm; 0 when neither has a point inside the other. */
double lava_outline_contact_depth(const float *segments, const uint32_t *segment_piece,
                                  uint32_t count, uint32_t a, uint32_t b);

#endif
