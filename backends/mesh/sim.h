/* Mesh backend internals: the model's constants, the icosphere template, blob and pool state and
   the stages each file provides (shared with tests/test_mesh.c). Not part of the ABI. */
#ifndef LAVA_MH_SIM_H
#define LAVA_MH_SIM_H

#include <stddef.h>
#include <stdint.h>
#include "lavalamp/backend.h"
#include "lavalamp/kit.h"
#include "lavalamp/prng.h"

/* The step's stages, in order (step.c names and times them; get_stats reports them). */
enum {
    LAVA_MH_STAGE_POOL_HEAT,
    LAVA_MH_STAGE_BLOB_HEAT,
    LAVA_MH_STAGE_EVENTS,
    LAVA_MH_STAGE_SPRINGS,
    LAVA_MH_STAGE_RIPPLES,
    LAVA_MH_STAGE_COLLIDE,
    LAVA_MH_STAGE_CONTAIN,
    LAVA_MH_STAGE_REPAIR,
    LAVA_MH_STAGE_COUNT
};

/* Parameter indices, in descriptor order. */
enum {
    LAVA_MHP_BLOBS,
    LAVA_MHP_LEVEL,
    LAVA_MHP_EDGE_STIFFNESS,
    LAVA_MHP_DIRECTION_STIFFNESS,
    LAVA_MHP_PRESSURE,
    LAVA_MHP_DAMPING,
    LAVA_MHP_HEAT,
    LAVA_MHP_COOLING,
    LAVA_MHP_SUBSTEPS,
    LAVA_MHP_BLOB_COUNT,
    LAVA_MHP_START_SPREAD,
    LAVA_MHP_COUNT
};

extern const lava_param_desc lava_mh_params[LAVA_MHP_COUNT];

/* ---- Model constants (docs/backend-mesh.md explains each) ------------------------------- */
#define LAVA_MH_PI 3.14159265358979323846
#define LAVA_MH_MAX_BLOBS 32         /* the `blobs` parameter's upper bound */
#define LAVA_MH_MELT_T 0.45          /* the density falls around this temperature ... */
#define LAVA_MH_MELT_RANGE 0.2       /* ... over +-this (a smooth step) */
#define LAVA_MH_DRAG 4.0             /* 1/s: liquid drag on a blob's mean velocity */
#define LAVA_MH_SURFACE_DRAG 0.3     /* 1/s: drag on vertex motion relative to the blob */
#define LAVA_MH_FORM_DRAG 0.6        /* 1/s: extra drag on the leading face (flattens it) */
#ifndef LAVA_MH_SHAPE_RISE
#define LAVA_MH_SHAPE_RISE 9.0       /* 1/(cm s): a rising free blob's stretch along y per
                                        cm/s of its speed */
#endif
#ifndef LAVA_MH_SHAPE_FALL
#define LAVA_MH_SHAPE_FALL 6.0       /* 1/(cm s): how much a falling one is pressed flat */
#endif
#define LAVA_MH_LIQUID_T_BOTTOM 0.30 /* liquid temperature at the bottom of the glass */
#define LAVA_MH_LIQUID_T_TOP 0.05    /* ... and at the top (linear in between) */
#define LAVA_MH_BULB_RATE 0.5        /* 1/s heating at the bulb's focus at heat 1, 25 W */
#define LAVA_MH_BULB_SPREAD 0.45     /* radial width of the heated region / bottom radius */
#define LAVA_MH_BULB_REACH 0.08      /* its vertical reach (Gaussian) / bottle height */
#define LAVA_MH_CONTACT_HEAT 1.0     /* 1/s: heat exchange of a vertex touching the pool */
#define LAVA_MH_MIX 0.4              /* 1/s: heat shared within a blob */
#define LAVA_MH_SAFETY 0.7           /* substep = SAFETY * the (Gershgorin) stability limit */
#define LAVA_MH_H_OUTER (1.0 / 120.0)/* longest contact pass (contacts move < an edge per pass) */
#define LAVA_MH_MAX_SUBSTEPS 4000    /* substeps one step() call may take */
#define LAVA_MH_MAX_WORK 4.0e7       /* vertex-substeps one step() call may spend */
#define LAVA_MH_MAX_SPEED 40.0       /* cm/s: faster vertices are slowed to this */
#define LAVA_MH_WALL_MARGIN 0.02     /* cm: vertices stay this far inside the glass */
#define LAVA_MH_PUSH_CAP 0.5         /* a contact moves a vertex <= this * edge per pass */
#define LAVA_MH_RESTITUTION 0.1      /* normal velocity kept after a blob-blob contact */
#define LAVA_MH_SEPARATION 0.5       /* share of a contact's depth cleared per pass by speed */
#define LAVA_MH_MAX_SEPARATION 5.0   /* cm/s: ... at no more than this parting speed */
#define LAVA_MH_COINCIDENT 0.25      /* centres nearer than this * radius: parted as wholes */
#define LAVA_MH_FRICTION 2.0         /* 1/s: tangential slip lost while resting on the pool */
#define LAVA_MH_VOLUME_CLAMP 0.8     /* pressure saturates at this volume strain */
#define LAVA_MH_VOLUME_SLACK 0.01    /* volume strain beyond this is projected away at once */
#define LAVA_MH_VOLUME_STEP 0.005    /* ... by at most this much per substep (gently) */
#define LAVA_MH_PRESSURE_DAMPING 0.5 /* breathing-mode damping, a fraction of critical */
#define LAVA_MH_SHAPE_LIMIT 0.12     /* a vertex may stray this * radius from its sphere ... */
#define LAVA_MH_SHAPE_STIFFNESS 800.0/* ... beyond it, pulled back at this rate, 1/s^2 */
#define LAVA_MH_SEED_SCALE 0.2       /* a newborn blob starts at this share of its radius */
#define LAVA_MH_GROW_TIME 3.0        /* s: a blob grows out of the pool over this */
#define LAVA_MH_ABSORB_TIME 3.0      /* s: a landed blob melts into the pool over this */
#define LAVA_MH_REST_TIME 1.5        /* s resting slowly on the pool before a blob melts in */
#define LAVA_MH_REST_SPEED 1.5       /* cm/s: slower than this counts as resting */
#define LAVA_MH_TETHER 30.0          /* 1/s^2: pull of a growing or melting blob's anchor */
#define LAVA_MH_TETHER_DAMP 6.0      /* 1/s: damping of that pull */
#define LAVA_MH_BLOB_SHARE 0.12      /* a blob's nominal share of the wax */
#define LAVA_MH_BIRTH_SMALLEST 0.35  /* the smallest blob born, of the largest */
#define LAVA_MH_POOL_RESERVE 0.3     /* the pool keeps at least this share of the wax */
#define LAVA_MH_BLOB_FIT 0.75        /* blob radius <= this * the narrowest glass radius */
#define LAVA_MH_BIRTH_T 0.7          /* pool centre this warm: a blob is born */
#define LAVA_MH_BIRTH_GAP 2.0        /* s: least time between births */
#define LAVA_MH_POOL_COOL 0.35       /* share of the cooling rate the thick pool gets */
#define LAVA_MH_LATENT 5.0           /* latent heat: within MELT_T +- MELT_RANGE the pool's wax
                                          needs 1 + this times the heat per degree */
#define LAVA_MH_POOL_CONDUCT 0.6     /* 1/s: heat shared between neighbouring pool columns */
#define LAVA_MH_POOL_DRAIN 0.8       /* 1/s: heat a growing blob takes from under it */
#define LAVA_MH_POOL_WAVE 5.0        /* cm/s: ripple speed on the pool */
#define LAVA_MH_POOL_RESTORE 150.0   /* 1/s^2: hydrostatic pull back to the rest shape */
#define LAVA_MH_POOL_DAMP 0.8        /* 1/s: ripple damping */
#define LAVA_MH_POOL_LAYER 1.0       /* cm: depth of wax moving with a ripple */
#define LAVA_MH_POOL_BULGE 0.9       /* a hot pool bulges by this * its mean depth ... */
#define LAVA_MH_POOL_BULGE_MAX 0.45  /* ... but by no more than this * the bottom radius */
#define LAVA_MH_POOL_SIDE_ROWS 4     /* rows of the pool's side along the glass */
#define LAVA_MH_HEAT_EVERY 4         /* a blob's heat and buoyancy are stepped every this
                                          many 1/120 s steps (staggered over the blobs) */
#define LAVA_MH_HEAT_DT (LAVA_MH_HEAT_EVERY / 120.0) /* ... or once this much is due */
#define LAVA_MH_GLASS_BINS 256    /* height bands of the glass's radius bound */
#define LAVA_MH_EDGE_BLOCK 32       /* vertices whose edge forces the force pass keeps at once */
#define LAVA_MH_RING 6               /* most edges (and faces) around an icosphere vertex */

typedef enum lava_mh_state {
    LAVA_MH_FREE = 0,
    LAVA_MH_GROWING = 1,   /* being born out of the pool */
    LAVA_MH_ABSORBING = 2  /* melting back into the pool */
} lava_mh_state;

/* The shared icosphere: a unit sphere subdivided `level` times, built as a barycentric grid
   of n = 2^level divisions on each of the icosahedron's 20 faces, so the fine triangle under
   any direction is found in O(1). Vertices 0..11 are the icosahedron's own. */
typedef struct lava_mh_template {
    int level, n;
    uint32_t vertex_count, face_count, edge_count;
    double *rest;             /* 3 per vertex: unit-sphere position */
    uint32_t *faces;          /* 3 per face, counter-clockwise seen from outside */
    uint32_t *edges;          /* 2 per edge, a < b, each undirected edge once */
    uint32_t *face_adj;       /* 3 per face: the face across edge (k, k+1) */
    double *edge_rest;        /* 3 per edge: rest vector rest[b] - rest[a] */
    double *edge_len;         /* per edge: its rest length on the unit sphere */
    double *edge_rest_soa;    /* the rest vectors again, all x, then all y, then all z (SIMD) */
    /* Each vertex's faces (at most LAVA_MH_RING) in ascending order, padded with
       face_count, a slot the force pass keeps at zero: the volume gradient is gathered per
       vertex in the order a scatter over faces would add it, the same sums bit for bit
       without the scatter's memory round trips. The springs: edges are sorted by their a,
       so vertex i's edges as a are edges edge_start[i] .. edge_start[i + 1] - 1; the force
       pass computes them at i and adds each to its b ahead (in edge order, as a gather of
       the vertex's edges in ascending order adds them: b's edges as b come first). */
    uint32_t *edge_start;     /* vertex_count + 1 offsets into edges */
    uint32_t *vface;          /* LAVA_MH_RING per vertex: face ids */
    /* The edge dashpots blend each edge's two velocities in edge order (Gauss-Seidel), so
       an edge must come after every earlier edge it shares a vertex with, and only then:
       edges in waves (each edge one wave after the last earlier edge it touches) keep that
       order, so give the same bits, while a wave's edges share no vertex and can be done
       at once. */
    uint32_t *wave_edges;     /* edge ids, wave by wave, ascending within a wave */
    uint32_t *wave_pairs;     /* ... their vertices a, b (2 per edge, one load less each) */
    uint32_t *wave_start;     /* wave_count + 1 offsets into wave_edges */
    uint32_t wave_count;
    uint32_t ico_faces[20][3];
    uint32_t ico_edges[30][2];
    uint32_t *grid;           /* per ico face, (n+1)(n+2)/2 vertex ids at grid point (i, j) */
    uint32_t *cell;           /* per ico face, n*n*2 fine face ids: (i, j) up / down, or ~0 */
    uint32_t grid_stride;     /* (n+1)(n+2)/2 */
    double mean_edge;         /* mean rest edge length on the unit sphere */
    double unit_volume;       /* volume of the unit template mesh (a little under 4/3 pi) */
    double rest_mean[3];      /* mean rest position (0 by symmetry, kept for exactness) */
} lava_mh_template;

/* One deformable blob (a slot; `alive` says whether it is in use). */
typedef struct lava_mh_blob {
    int alive;
    uint32_t id;
    lava_mh_state state;
    double volume_full;       /* cm^3 at full size */
    double radius_full;       /* cm: template radius giving volume_full */
    double fill;              /* current share of volume_full (grows / shrinks), (0, 1] */
    double progress;          /* 0..1 through growing or absorbing */
    double fill_start;        /* fill when absorbing began */
    double *p, *v;            /* 3 per vertex: position cm, velocity cm/s */
    double *g;                /* 3 per vertex: 6 x the volume gradient (summed face normals) */
    double *t;                /* per vertex temperature 0..1 */
    double *buoy;             /* per vertex buoyancy, cm/s^2 (from t, at each heat step) */
    double heat_due;          /* s of heating not yet applied (see LAVA_MH_HEAT_EVERY) */
    double q[4];              /* best-fit rotation from rest, quaternion (w, x, y, z) */
    double centre[3], vmean[3];
    double bmin[3], bmax[3];  /* bounding box after the last move or contact pass */
    double volume;            /* current mesh volume, cm^3 */
    double anchor[3];         /* where a growing or melting blob is pulled to */
    double push[3];           /* extra acceleration on every vertex, cm/s^2 (0; tests load) */
    double rest_time;         /* s spent slow and touching the pool */
    double free_time;         /* s since it was released */
    int pool_contact;         /* 1: collides with the pool surface */
    uint32_t pool_touch;      /* vertices that touched the pool in the last step */
    uint32_t contact_vertices;/* vertices pushed out of other blobs in the last step */
    /* Collision frame, rebuilt when another blob's box overlaps this one's: first only its
       bounding sphere (frame_valid 1), the planes too once a pair's spheres overlap (2). */
    int frame_valid;
    double fc[3];             /* centre used by the frame */
    double fr;                /* farthest vertex from fc when the sphere was made, cm */
    double fpad;              /* cm: the most its vertices were pushed since (contacts) */
    double fn[20][3];         /* icosahedron face normals */
    double fnx[20], fny[20], fnz[20]; /* the same by component, for the SIMD plane loops */
    double fd[20];            /* plane offsets from the centre (ico face) */
    double fdi[20];           /* offsets pushed out to the blob's farthest vertex */
    double fe0[20][3], fe1[20][3], fa[20][3]; /* face corner a and edges, relative to fc */
    double fden[20][4];       /* d00, d01, d11, 1/det of the barycentric solve */
} lava_mh_blob;

/* The pool: a heightfield disc of rings (ring i holds 6i columns) over the glass's bottom,
   closed by a side along the glass and a bottom disc for drawing and for its volume. */
typedef struct lava_mh_pool {
    int rings;
    uint32_t top_count;       /* 1 + 3 rings (rings + 1) columns */
    uint32_t *ring_start;     /* rings + 2 entries */
    double *u, *theta;        /* per column: radial fraction, angle */
    double *cs, *sn;          /* per column: cos and sin of its angle */
    double *heat_target, *heat_decay; /* per column: cached heating for heat_key */
    double *heat_decay_melting; /* ... and its decay inside the melting range (latent heat) */
    double heat_key[4];       /* bulb rate, cooling, reference radius, dt of that cache */
    double *h, *w, *t;        /* per column: surface height cm, its velocity, temperature */
    double *h_rest;           /* per column: rest height (level + bulge) */
    double *acc;              /* per column scratch */
    double *tmp;              /* per column scratch */
    uint32_t *nbr_start, *nbr;/* column adjacency (CSR) */
    double level;             /* height of the flat part of the rest surface, cm */
    double volume_target;     /* cm^3 the pool should hold */
    double volume;            /* cm^3 its mesh holds now */
    double centroid_y;        /* cm: height of its centre of volume */
    double column_mass;       /* ripple mass per column (cm^3 of wax) */
    double wave;              /* 1/s^2: neighbour coupling of the heights */
    double ref_radius;        /* radius used to map (x, z) to columns */
    double top_max;           /* highest column after the last ripple step */
    double bulge_scale;       /* cm of bulge at full heat */
    /* The closed mesh: top columns, then side rows, then the bottom disc. */
    uint32_t vertex_count, index_count;
    uint32_t *indices;
    double *pos;              /* 3 per mesh vertex */
} lava_mh_pool;

struct lava_sim {
    lava_lamp lamp;
    double param[LAVA_MHP_COUNT];
    uint64_t seed;
    lava_prng rng;
    lava_mh_template tpl;
    uint32_t max_blobs;
    uint32_t forced_blobs;    /* blob_count: > 0 holds that many out (no births, no melting) */
    lava_mh_blob blobs[LAVA_MH_MAX_BLOBS];
    lava_mh_pool pool;

    /* Derived from the parameters (docs/backend-mesh.md, "stable step"). */
    double k_edge, k_dir, k_damp; /* 1/s^2, 1/s^2, 1/s per unit mass at the mesh's scale */
    double k_pressure;            /* 1/s^2 */
    double stable_h;              /* largest stable substep, s */
    double contact_dt;            /* length of the current contact pass, s */
    double clamp_share;           /* 1, or < 1 when the work cap forced softer springs */
    int warned_clamp;

    double bottom_radius;     /* glass radius at y = 0 */
    /* A lower bound of the inner radius squared in each of LAVA_MH_GLASS_BINS height bands:
       a vertex nearer the axis than that needs no exact glass test (containment). */
    double glass_lo2[LAVA_MH_GLASS_BINS];
    double glass_bin_scale;   /* bins per cm */
    double blob_volume;       /* cm^3: nominal volume of one blob */
    double blob_radius_max;   /* cm */
    double bulb_sigma, bulb_reach;

    /* Time and counters. */
    double sim_time, since_birth;
    double birth_volume;  /* cm^3: the next blob's, once drawn (0: not yet) */
    uint64_t substeps_done;
    uint64_t heat_tick;       /* chunks stepped: picks which blobs heat (LAVA_MH_HEAT_EVERY) */
    uint32_t next_id;
    uint64_t births, absorptions, collisions, outside_found, non_finite_found;
    double touch_time[LAVA_MH_MAX_BLOBS][LAVA_MH_MAX_BLOBS]; /* last contact, s (slots) */

    /* Frame buffers, sized at create. */
    lava_vertex *fverts;      /* max_blobs * vertices + the pool's */
    uint32_t *fpool_indices;
    lava_mesh *fmeshes;
    lava_diag_point *fpoints;
    lava_diag_line *flines;
    lava_diag_box *fboxes;
    double *fnormals;         /* 3 per vertex scratch (largest of blob and pool) */
    lava_kit_profile profile; /* time in each stage since create (step.c) */
    double *work;             /* force pass scratch: 4 per face (+1 zero slot), 4 per vertex
                                 (kept zero between passes), 4 per edge of an edge block */
};

/* icosphere.c: builds the unit icosphere of `level` (0..3). Returns 0, or -1 (out of memory). */
int lava_mh_template_build(lava_mh_template *t, int level);
/* icosphere.c: frees what lava_mh_template_build allocated. */
void lava_mh_template_free(lava_mh_template *t);
/* icosphere.c: volume of a closed mesh with the template's faces at positions p (3 per vertex). */
double lava_mh_volume(const lava_mh_template *t, const double *p);

/* blob.c: allocates a slot's arrays for the template. Returns 0 or -1. */
int lava_mh_blob_alloc(lava_mh_blob *b, const lava_mh_template *t);
/* blob.c: frees a slot's arrays. */
void lava_mh_blob_free(lava_mh_blob *b);
/* blob.c: makes slot b a resting sphere of the given share of volume_full around centre. */
void lava_mh_blob_place(lava_sim *s, lava_mh_blob *b, const double centre[3]);
/* blob.c: recomputes the rates and the stable substep after a parameter change. */
void lava_mh_derive(lava_sim *s);
/* blob.c: share (<= 1) of every stiffness that makes a substep of h stable (the work cap's
   safety net). */
double lava_mh_clamp_share(const lava_sim *s, double h);
/* blob.c: per step: one blob's temperatures (bulb, liquid, sharing) and buoyancy. */
void lava_mh_blob_heat(lava_sim *s, lava_mh_blob *b, double dt);
/* forces.c: one substep of h: restores the blob's volume beyond the slack, finds its vertices'
   accelerations (the two edge springs, pressure, shape limiter, buoyancy, form drag, anchor)
   and moves them (symplectic Euler with exact drag and damping), clamps their speed and
   updates the box. */
void lava_mh_blob_substep(lava_sim *s, lava_mh_blob *b, double h);
/* blob.c: fills glass_lo2 for the lamp's bottle (at create). */
void lava_mh_glass_bounds(lava_sim *s);
/* blob.c: keeps every vertex inside the glass and above the pool; updates the box. h is the
   contact pass's length. */
void lava_mh_blob_contain(lava_sim *s, lava_mh_blob *b, double h);
/* blob.c: true if every value of the blob is finite. */
int lava_mh_blob_finite(const lava_sim *s, const lava_mh_blob *b);
/* blob.c: rest radius of the blob now (its fill included), cm. */
double lava_mh_blob_radius(const lava_sim *s, const lava_mh_blob *b);

/* collide.c: pushes vertices of touching blobs out of each other (boxes, then the 20
   icosahedron planes, then the fine face under the vertex); counts contacts begun. */
void lava_mh_collide(lava_sim *s);
/* collide.c: signed depth of point x inside blob b along the ray from its centre (> 0: inside),
   with the face normal to push along; 0 when the point is clearly outside. */
double lava_mh_inside_depth(const lava_sim *s, lava_mh_blob *b, const double x[3],
                              double normal[3], uint32_t tri[3], double weight[3]);

/* pool.c: allocates the pool's columns and mesh for `rings` rings. Returns 0 or -1. */
int lava_mh_pool_alloc(lava_mh_pool *p, int rings);
/* pool.c: frees the pool. */
void lava_mh_pool_free(lava_mh_pool *p);
/* pool.c: lays the pool flat and cold, holding `volume` cm^3. */
void lava_mh_pool_init(lava_sim *s, double volume);
/* pool.c: per step: column temperatures, the bulge and the rest shape. */
void lava_mh_pool_heat(lava_sim *s, double dt);
/* pool.c: one substep of the surface's ripples. */
void lava_mh_pool_substep(lava_sim *s, double h);
/* pool.c: pool surface height under (x, z), with up to 4 columns and weights for reactions. */
double lava_mh_pool_height(const lava_sim *s, double x, double z, uint32_t col[4],
                             double wt[4]);
/* pool.c: recomputes the closed mesh's positions, its volume and centre of volume. */
void lava_mh_pool_mesh(lava_sim *s);
/* pool.c: moves the surface as a whole so the pool holds exactly its target volume. */
void lava_mh_pool_volume_fix(lava_sim *s);
/* pool.c: heat taken from the columns within `radius` of (x, z) at `rate` 1/s over dt. */
void lava_mh_pool_drain(lava_sim *s, double x, double z, double radius, double rate, double dt);
/* pool.c: mean temperature of the columns within `radius` of the axis. */
double lava_mh_pool_centre_temperature(const lava_sim *s, double radius);

/* step.c: advances the lamp by dt (the descriptor's step): chunks of at most 0.1 s, each heat,
   births and melting, then contact passes of at most 1/120 s, each with the stable spring
   substeps it needs; every stage timed into s->profile. */
void lava_mh_advance(lava_sim *s, double dt);
/* step.c: the stages' names, indexed by LAVA_MH_STAGE_* (get_stats reports them). */
extern const char *const lava_mh_stage_names[LAVA_MH_STAGE_COUNT];

/* events.c: growth, landing and melting of each blob over dt (volume moving between it and
   the pool), then a birth if the pool's centre is hot enough. */
void lava_mh_events(lava_sim *s, double dt);
/* events.c: finds and repairs non-finite state (counted; must never happen). */
void lava_mh_repair(lava_sim *s);
/* events.c: starts a blob of `volume` cm^3 at `centre` (growing when `grow`, else full size,
   free, at temperature `temp`). Returns the slot, or NULL if none is free. */
lava_mh_blob *lava_mh_spawn(lava_sim *s, const double centre[3], double volume, double temp,
                            int grow);

/* frame.c: the descriptor's fill_frame: meshes of the pool and the visible blobs, diagnostics. */
void lava_mh_fill_frame(lava_sim *s, const lava_demand *demand, lava_frame *frame);

/* Bottle radius at height y minus the wall margin, never below 0. */
static inline double lava_mh_inner_radius(const lava_sim *s, double y)
{
    double r = lava_bottle_radius(&s->lamp.bottle, y) - LAVA_MH_WALL_MARGIN;
    return r > 0.0 ? r : 0.0;
}

/* Liquid temperature at height y: warmer low than high, and warmer in a warmer room. */
static inline double lava_mh_liquid_t(const lava_sim *s, double y)
{
    double f = y / s->lamp.bottle.height;
    f = f < 0.0 ? 0.0 : f > 1.0 ? 1.0 : f;
    return LAVA_MH_LIQUID_T_BOTTOM + (LAVA_MH_LIQUID_T_TOP - LAVA_MH_LIQUID_T_BOTTOM) * f +
           lava_kit_room_shift(&s->lamp);
}

#endif
