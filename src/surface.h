/* Isosurface extractor: turns each metaball group of a frame into its own closed, outward-wound,
   welded triangle mesh by marching cubes that follows the surface from the balls (faces
   with their inside corners on one diagonal decided by the bilinear saddle, alike from
   both cells, so meshes stay closed). The field, its analytic gradient and temperature are
   evaluated at lattice corners (in dense bricks, each once per group); a vertex starts at
   the root of the cubic Hermite fit along its edge, with the corners' gradients
   interpolated as its normal, and is then moved along that normal by half its facets' mean
   sag so that the mesh straddles the surface (every vertex within ~0.02 cell of it). A third
   of the triangles marching tetrahedra made, for a smaller distance to the surface. */
#ifndef LAVA_SURFACE_H
#define LAVA_SURFACE_H

#include <stdint.h>
#include "lavalamp/backend.h"
#include "geometry.h"

/* The field of one group is F(p) = w * sum_i k(|p - c_i| / R_i), with the compact polynomial
   kernel k(a) = (1 - a^2)^3 for a < 1 and 0 beyond (R_i = the ball's support radius, w = the
   group's weight). A lone ball's peak is w, so the default threshold 0.5 puts the surface of a
   lone ball of weight 1 at r = R * sqrt(1 - 0.5^(1/3)) = 0.4542 R (lava_surface_iso_radius).
   Blobs never blend: every group is surfaced against its own field only, so two blobs that
   touch show as two surfaces pressed together. */

#define LAVA_SURFACE_DEFAULT_THRESHOLD 0.5
#define LAVA_SURFACE_DEFAULT_CELL 0.25       /* cm */
#define LAVA_SURFACE_DEFAULT_MIN_CELL 0.05   /* cm */
#define LAVA_SURFACE_DEFAULT_MAX_CELL 2.0    /* cm */
#define LAVA_SURFACE_HARD_MIN_CELL 0.01      /* cm; no bounds may go below it */
#define LAVA_SURFACE_HARD_MAX_CELL 100.0     /* cm */
/* Caps per call. At the defaults a call holds at most about 170 MB (output, and scratch of
   at most max_cells / 256 + 64 field bricks of 31 KB each); a view-sized lamp needs a few
   hundred thousand triangles and about a hundred bricks. */
#define LAVA_SURFACE_DEFAULT_MAX_TRIANGLES (1u << 20)
#define LAVA_SURFACE_DEFAULT_MAX_CELLS (1u << 20)
#define LAVA_SURFACE_HARD_MAX_TRIANGLES (1u << 24) /* larger requests are lowered to this */
#define LAVA_SURFACE_HARD_MAX_CELLS (1u << 24)

/* Balls outside these limits are skipped as bad input (counted in balls_skipped). */
#define LAVA_SURFACE_MAX_COORD 1000.0        /* cm from the origin, any axis */
#define LAVA_SURFACE_MIN_RADIUS 1e-3         /* cm */
#define LAVA_SURFACE_MAX_RADIUS 100.0        /* cm */
#define LAVA_SURFACE_MAX_SUPPORT_SCALE 4.0

typedef struct lava_surface lava_surface;

/* The fields a call surfaced, as it surfaced them (lava_surface_options.fields): for the ray
   tracer, which intersects the wax's own field rather than its triangles. Group g's surface
   is where
       own(p) - level * max(0, other(p) - 1) = level,
   own and other being sums of weight * (1 - |p - c|^2 / r^2)^3 over its nodes [first,
   first + own_count) and, after them, the other blobs' nodes that press on it (their weights
   already over their own blob's level), other_count of them. Its triangles are
   [index_first, index_end) of the call's output, its cells `cell` cm. */
typedef struct lava_surface_node {
    float x, y, z, radius, weight, temperature;
} lava_surface_node;

typedef struct lava_surface_group_field {
    uint32_t first, own_count, other_count;
    float level;
    float cell;
    uint32_t index_first, index_end;
} lava_surface_group_field;

typedef struct lava_surface_fields {
    lava_surface_node *nodes;
    size_t node_count, node_cap;
    lava_surface_group_field *groups;
    uint32_t group_count, group_cap;
    int out_of_memory;            /* a group could not be recorded (its triangles still are) */
} lava_surface_fields;

/* Frees what a record holds and zeroes it. */
void lava_surface_fields_free(lava_surface_fields *f);

typedef struct lava_surface_options {
    double cell_size;            /* cm, edge of a grid cell; clamped to [min_cell, max_cell] */
    double min_cell, max_cell;   /* cm, bounds (themselves kept inside the hard bounds) */
    double threshold;            /* iso level of F; a lone ball's peak is its group's weight */
    double y_min, y_max;         /* surface only cells overlapping [y_min, y_max] (cm): the
                                    visible part of the bottle; +-INFINITY = everything */
    uint32_t max_triangles;      /* cap per call (0 = default); reaching it or max_cells ends
                                    the call there (later groups too), see LAVA_SURFACE_CAP_* */
    uint32_t max_cells;          /* cap on cells examined per call (0 = default) */
    /* Optional, one per group (NULL = all 1): scales the group's field, 0..1. The surface of
       a group shrinks smoothly as its weight falls and vanishes below threshold / peak. The
       kernel is compact, so a ball moving from one group to another changes each surface
       only within its support radius (none of the seed report's whole-pool jumps); what
       does change at once, the neck between a blob and the pool, blend_time smooths. */
    const float *group_weights;
    int append;                  /* 1: keep what `out` holds and add after it (e.g. behind
                                    a backend's meshes); 0: clear it first */
    /* Gradual merges and splits (0 = off: each call stands alone). With blend_time > 0 the
       extractor remembers the previous call's groups by blob_id, and when a blob_id vanishes
       into another group (a merge) or appears out of one (a split) it blends the two over
       blend_time seconds of `time`: the pair is drawn as two surfaces plus a bridge group
       (the small blob's balls and the big one's near them) whose weight runs from 1/2,
       where it stays inside the two surfaces, to 1, where it is their merged surface (a
       merge; a split runs the other way). So the neck grows or pinches off over the blend
       instead of appearing or vanishing in one frame. Balls are matched across calls by
       position (within a quarter of their radius). `time` going backwards starts afresh. */
    double blend_time;           /* seconds; 0 = off */
    double time;                 /* this call's time, seconds (simulated time suits) */
    /* Wax as smooth and as big as the wax (both 0 = off: the field as above).
       support_scale in [1, LAVA_SURFACE_MAX_SUPPORT_SCALE] draws every ball's support that
       much wider; above 1 a group's balls are first gathered onto lattice nodes half the
       widened support apart (each ball shared by trilinear weights among its eight
       nearest, so the field moves continuously with the balls), for less splatting. A
       support wider than the spacing of the balls averages them: the surface is that of
       the wax, not of each ball in it. ball_volume > 0 is the wax each ball stands for
       (cm^3): each whole group whose surface is closed is then drawn at the level where it
       encloses ball_count * ball_volume, found by Newton's method on the mesh's volume (a
       blob's level is kept by blob_id for the next call, so one pass usually suffices), and
       threshold is only the first guess, as a fraction of the field at the group's
       centres. Blending bridges and part-visible groups take their blob's last level. */
    double support_scale;
    double ball_volume;
    /* With ball_volume, no group is drawn with cells coarser than its radius (that of a
       sphere of its wax) over this, so that a small blob is not a faceted lump; 0 = the
       default, LAVA_SURFACE_CELLS_PER_RADIUS. Kept within [1, 8]. */
    double cells_per_radius;
    /* Non-NULL: every group surfaced is recorded here as well (emptied first), with the
       nodes and level its surface was made at. */
    lava_surface_fields *fields;
} lava_surface_options;

#define LAVA_SURFACE_CELLS_PER_RADIUS 3.0


enum {
    LAVA_SURFACE_CELL_CLAMPED = 1u << 0,      /* cell_size was outside [min_cell, max_cell]
                                                 (or not finite) and was changed */
    LAVA_SURFACE_THRESHOLD_CLAMPED = 1u << 1, /* threshold was not in [1e-3, 1e3] */
    LAVA_SURFACE_BOUNDS_CLAMPED = 1u << 2,    /* min/max cell were outside the hard bounds,
                                                 reversed, or not finite */
    LAVA_SURFACE_CAP_TRIANGLES = 1u << 3,     /* max_triangles reached: output truncated */
    LAVA_SURFACE_CAP_CELLS = 1u << 4,         /* max_cells reached: output truncated */
    LAVA_SURFACE_OUT_OF_MEMORY = 1u << 5,     /* an allocation failed: output truncated */
    LAVA_SURFACE_OPTIONS_CLAMPED = 1u << 6    /* a weight or the y range was not usable */
};

typedef struct lava_surface_report {
    uint32_t flags;              /* LAVA_SURFACE_* bits */
    double cell_size;            /* cm, the cell size actually used */
    double threshold;            /* the iso level actually used */
    uint32_t groups_surfaced;    /* groups that had at least one usable ball */
    uint32_t groups_skipped;     /* empty groups, weight 0, all balls bad or out of y range */
    uint32_t balls_used;
    uint32_t balls_skipped;      /* non-finite, out of LAVA_SURFACE_MAX_* limits */
    uint64_t cells_visited;      /* cells whose corners were examined (seed walks + flood) */
    uint64_t field_samples;      /* lattice corners evaluated (whole bricks, once each) */
    uint32_t vertices, triangles;
    uint32_t groups_volume_true; /* groups drawn at the level that encloses their wax */
    uint32_t passes;             /* surface passes over those groups (1 each when the kept
                                    levels still held) */
    double volume_error_max;     /* the largest |enclosed / wax - 1| among them */
    double volume_enclosed;      /* cm^3 their surfaces enclose (blending bridges, which
                                    overlap the blobs they join, are not among them) */
    double volume_wax;           /* cm^3 of wax their balls stand for */
    uint32_t bridge_triangles;   /* triangles of blending bridges: the call's last ones (they
                                    overlap the blobs they join, so a blob's measures leave
                                    them out) */
} lava_surface_report;

/* Options with every default filled in (threshold 0.5, cell 0.25 cm, no y range, default
   caps, no weights). */
lava_surface_options lava_surface_options_default(void);

/* Creates an extractor. Its scratch memory (bricks, hash tables, ball grid, work stack) grows to the
   largest frame seen and is then reused, so steady-state builds allocate nothing. NULL if out
   of memory. */
lava_surface *lava_surface_create(void);

/* Frees the extractor and its scratch memory (NULL is fine). */
void lava_surface_destroy(lava_surface *s);

/* A planar backend's groups (balls in the plane z = 0) made round: each ball swept about a
   vertical axis (the middle of the run of its group's balls across at its height) over the
   half turn on its side, into balls about 0.6 of a support apart, their supports to be drawn
   support_scale times as wide (as lava_surface_options.support_scale; outside
   [1, LAVA_SURFACE_MAX_SUPPORT_SCALE]: 1). The swept groups are in the extractor's memory,
   valid until the next call. *out is them, or groups itself when there are none; -1 when
   out of memory (*out is then groups). */
int lava_surface_sweep_planar(lava_surface *s, const lava_metaball_group *groups,
                              uint32_t count, double support_scale,
                              const lava_metaball_group **out);

/* Clears `out` (unless opt->append) and fills it with the surfaces of `groups`: each group
   its own closed mesh (open only where the y range cuts it or a cap stopped the call),
   vertices welded within a group, triangles counter-clockwise seen from outside, unit
   outward normals from the field's gradient, temperature = field-weighted mean of the balls'
   temperatures. opt NULL means defaults; report may be NULL (its counts cover this call
   only). Bad balls and empty groups are skipped. Returns 0, or -1 if s or out is NULL or
   memory ran out (out then holds the whole cells done so far). One extractor serves one
   thread at a time. */
int lava_surface_build(lava_surface *s, const lava_metaball_group *groups, uint32_t count,
                       const lava_surface_options *opt, lava_geometry *out,
                       lava_surface_report *report);

/* How many pixels of the glass on screen one cell spans when the view sizes the grid: finer
   adds triangles nobody can see, coarser shows facets (docs/ARCHITECTURE.md, "Demand").
   Chosen by measurement: against a 1.6 px cell, 8 px changes 0.14% of a 600x900 frame's
   pixels by more than 16/255 (5 px: 0.02%, 10 px: 0.25%, where outlines start to facet) for
   less than half the surface and triangle cost of 5 px. */
#define LAVA_SURFACE_PIXELS_PER_CELL 8.0

/* Cell size (cm) that gives `pixels_per_cell` pixels per cell when a glass of
   `bottle_height_cm` spans `bottle_pixels` on screen, clamped to the default bounds
   [LAVA_SURFACE_DEFAULT_MIN_CELL, LAVA_SURFACE_DEFAULT_MAX_CELL]. Bad input gives the
   default cell. */
double lava_surface_cell_for_view(double bottle_height_cm, double bottle_pixels,
                                  double pixels_per_cell);

/* The field of a group at p, by brute force in double precision (the reference the extractor
   approximates): returns F(p) and, when non-NULL, writes its gradient into grad and the
   field-weighted mean temperature into temperature (0 where F = 0). Skips bad balls the way
   lava_surface_build does. */
double lava_surface_field(const lava_ball *balls, uint32_t count, double weight,
                          const double p[3], double grad[3], double *temperature);

/* Radius of the iso-surface of a lone ball: R * sqrt(1 - (threshold / weight)^(1/3)), or 0
   when the ball's peak does not reach the threshold. */
double lava_surface_iso_radius(double support_radius, double threshold, double weight);

#endif
