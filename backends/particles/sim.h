/* Particle backend internals: the model's constants, the simulation state shared by its files
   (and by tests/test_particles.c), and the stages each file provides. Not part of the ABI. */
#ifndef LAVA_PT_SIM_H
#define LAVA_PT_SIM_H

#include <stddef.h>
#include <stdint.h>
#include "lavalamp/backend.h"
#include "lavalamp/kit.h"
#include "blobs.h"
#include "grid.h"
#include "lavalamp/prng.h"

/* The pair sweep and the neighbour search use SSE2 where the compiler has it (-DLAVA_PT_SCALAR:
   the scalar loops, the same bits). */
#if defined(__SSE2__) && !defined(LAVA_PT_SCALAR)
#include <emmintrin.h>
#define LAVA_PT_SSE 1
#endif

/* The step's stages, in order (step.c names and times them; get_stats reports them). */
enum {
    LAVA_PT_STAGE_NEIGHBOURS,
    LAVA_PT_STAGE_PAIRS,
    LAVA_PT_STAGE_TENSION,
    LAVA_PT_STAGE_BODY,
    LAVA_PT_STAGE_COLLIDE,
    LAVA_PT_STAGE_MOVE,
    LAVA_PT_STAGE_SEPARATE,
    LAVA_PT_STAGE_WALLS,
    LAVA_PT_STAGE_HEAT,
    LAVA_PT_STAGE_BLOBS,
    LAVA_PT_STAGE_COUNT
};

/* Parameter indices, in descriptor order. */
enum {
    LAVA_PTP_PARTICLES,
    LAVA_PTP_BOND_STRENGTH,
    LAVA_PTP_BOND_LENGTH,
    LAVA_PTP_SPLIT_DISTANCE,
    LAVA_PTP_HEAT,
    LAVA_PTP_COOLING,
    LAVA_PTP_SUBSTEPS,
    LAVA_PTP_START_SPREAD,
    LAVA_PTP_SURFACE_TENSION,
    LAVA_PTP_COUNT
};

extern const lava_param_desc lava_pt_params[LAVA_PTP_COUNT];

/* ---- Model constants (docs/backend-particles.md explains each) -------------------------- */
#define LAVA_PT_DRAG 5.0               /* 1/s, linear drag towards the liquid's velocity */
#define LAVA_PT_DRAG_INTERIOR 0.25     /* share of the drag a fully buried particle feels */
#define LAVA_PT_AGITATION 1.0          /* cm^2/s^2: thermal speed^2 per axis of wax at T = 1 */
#define LAVA_PT_LIQUID_T_BOTTOM 0.12   /* liquid temperature at the bottom of the glass */
#define LAVA_PT_LIQUID_T_TOP 0.0       /* ... and at the top (linear in between) */
#define LAVA_PT_MERGE_T 0.1            /* both touching particles this warm: blobs may merge */
#define LAVA_PT_CONDUCTION 0.1         /* 1/s per bonded neighbour at a spacing of SURFACE_DEPTH */
#define LAVA_PT_SURFACE_DEPTH 0.5      /* cm: surface drag and cooling per exposed particle, and
                                          conduction, are scaled to this spacing */
#define LAVA_PT_EXPOSURE_BULK 0.12     /* exposure of wax inside a blob: a disordered packing has
                                          fewer than 12 bonded neighbours; only the excess over
                                          this is surface */
#define LAVA_PT_COOL_INTERIOR 0.2      /* share of the cooling rate a fully buried particle gets */
#define LAVA_PT_REFERENCE_SPACING 0.283 /* cm: the spacing the two corrections below are 1 at
                                           (ultra's 10000 particles in the default lamp) */
#define LAVA_PT_COHESION_EXPONENT 0.4  /* cohesion scales as (reference / h)^this ... */
#define LAVA_PT_DRAG_EXPONENT 0.12     /* ... and drag as (h / reference)^this, so coarse wax
                                          towers, splits and moves as fine wax does */
#define LAVA_PT_NEIGHBOURS_FULL 12.0   /* bonded neighbours of a buried particle */
#define LAVA_PT_BULB_RATE 1.5          /* 1/s heating at the bulb's focus at heat 1 ... */
#define LAVA_PT_BULB_REFERENCE (LAVA_KIT_BULB_POWER / 150.0) /* ... and this bulb power per wax
                                                             volume, W/cm^3 */
#define LAVA_PT_BULB_SPREAD 0.3        /* radial width of the heated region / bottom radius */
#define LAVA_PT_BULB_DEPTH 1.0         /* its vertical reach / depth of the wax spread flat */
#define LAVA_PT_BOND_SOFTENING 0.8     /* attraction of wax at T = 1 is this much weaker */
#define LAVA_PT_CUTOFF 1.3             /* bond cutoff, in bond lengths */
#define LAVA_PT_TAPER 1.1              /* bonds taper smoothly to 0 from here to the cutoff */
#define LAVA_PT_R_MIN 0.5              /* bond law evaluated at no less than this * L */
#define LAVA_PT_DAMPING 0.1            /* bond dashpot, as a fraction of critical damping */
#define LAVA_PT_RESTITUTION 0.5        /* normal velocity kept after bouncing off the glass */
#define LAVA_PT_MAX_SPEED 50.0         /* cm/s: faster particles are slowed to this */
#define LAVA_PT_COORDINATION 12.0      /* stiff neighbours per particle, in the step bound */
#define LAVA_PT_SAFETY 0.8             /* substep = SAFETY * the (Gershgorin) stability limit */
#define LAVA_PT_BLOB_INTERVAL (1.0 / 30.0) /* simulated seconds between blob passes */
#define LAVA_PT_MAX_WORK 4.0e6         /* particle-substeps one step() call may spend */
#define LAVA_PT_MAX_SUBSTEPS 20000     /* substeps one step() call may take */
#define LAVA_PT_RADIUS 0.6204          /* particle radius / spacing: a sphere of its volume */
#define LAVA_PT_BALL_SUPPORT 2.2       /* reported ball support radius / spacing */
#define LAVA_PT_LINES_PER_PARTICLE 4   /* cap on diagnostic bond lines */
#define LAVA_PT_CONTACTS_PER_PARTICLE 16 /* hard cap on the contact list */
#define LAVA_PT_NEIGHBOURS_MAX 64      /* hard cap on listed neighbours per particle (mean) */
#define LAVA_PT_SKIN 0.25              /* neighbour list skin / interaction range */
#define LAVA_PT_PAD 4                  /* neighbour entries per particle: a multiple of this
                                          (the SIMD block), padded with the sentinel n */
#define LAVA_PT_CONTACT_SET 2048       /* blob pairs remembered per pass (power of two) */
#define LAVA_PT_TENSION_MIN_PARTICLES 32 /* smaller blobs are left to their bonds (an affine
                                           fit of a few is most of their cohesion) ... */
#define LAVA_PT_TENSION_MIN_VOLUME 3.0   /* ... and so are drops under this many cm^3, at any
                                           count (the wide support draws them round) ... */
#define LAVA_PT_TENSION_MAX_SHARE 0.2    /* ... and masses of more than this share of the wax:
                                           a drop is drawn round, a lifted pool is not */
#define LAVA_PT_TENSION_EASE 3.0       /* s: a blob's pull grows from 0 over its first
                                           seconds free, so nothing snaps at a split */
#define LAVA_PT_TENSION_DAMPING 0.5    /* the shape's damping, as a fraction of critical */
#define LAVA_PT_WALL_BANDS 64          /* height bands of the glass's inner radius bound */

/* What a pair reads of a particle, and what it adds to it (one cache line half each). */
typedef struct lava_pt_body { float x, y, z; uint32_t blob; float vx, vy, vz, t; } lava_pt_body;
typedef struct lava_pt_acc { float ax, ay, az, heat, nb, pad[3]; } lava_pt_acc;

struct lava_sim {
    lava_lamp lamp;
    double param[LAVA_PTP_COUNT];
    uint64_t seed;
    uint32_t n;

    /* Lengths derived from the lamp and parameters (cm) and rates. */
    double spacing;        /* h: cube root of wax volume per particle */
    double bond_length;    /* L */
    double cutoff;         /* bond cutoff, LAVA_PT_CUTOFF * L */
    double taper;          /* taper start */
    double split;          /* split distance D, cm */
    double radius;         /* particle radius (walls, collisions) */
    double contact;        /* contact distance between particles of two blobs */
    double bond_accel;     /* B/m: bond force per unit mass scale, cm/s^2 */
    double stable_dt;      /* largest substep the bond stiffness allows (with safety) */
    double damping;        /* bond dashpot rate, 1/s */
    double lattice_ratio;  /* relaxed nearest-neighbour distance / L (fcc, zero pressure) */
    double bulb_sigma;     /* radial width of the heated region, cm */
    double bulb_depth;     /* its vertical reach, cm */
    double skin;           /* neighbour list margin, cm */
    double surface_scale;  /* SURFACE_DEPTH / spacing */
    double drag_scale;     /* (spacing / REFERENCE_SPACING)^DRAG_EXPONENT */
    /* Per height band, the square of a radius no particle centre within it can reach the
       glass from (below min r - rp over the band): particles inside it skip the wall test. */
    double wall_clear2[LAVA_PT_WALL_BANDS];
    double wall_band_scale; /* bands per cm of height */

    /* Particles, structure of arrays (their pair sums, acceleration, heat flow and bonded
       neighbours, are in acc[], written by the pair sweep and read by the later stages). */
    float *x, *y, *z, *vx, *vy, *vz, *t;
    uint32_t *blob;        /* dense blob index of each particle */
    float *spare_f;        /* the arrays above are re-sorted into cell order each substep */
    uint32_t *spare_u;     /* through these spares (pointer swaps, no copies back) */

    /* Blobs, dense index 0..blob_count-1. */
    uint32_t blob_count;
    uint32_t *blob_id;     /* stable id */
    uint32_t *blob_size;
    uint8_t *blob_grounded;
    float *blob_vy;        /* mean vertical velocity (scratch of the blob pass) */
    float *blob_age;       /* seconds since it was last split, merged or on the bottom */
    float *blob_age_spare; /* the blob pass writes the new ages here, then swaps */
    uint32_t next_blob_id;

    /* Work buffers. */
    lava_pt_grid grid;       /* physics cell list */
    uint32_t *nbr_start;   /* n + 1: neighbour list (CSR), each pair once */
    uint32_t *nbr;
    uint32_t nbr_count, nbr_cap;
    int nbr_valid;
    uint64_t nbr_builds;
    float *x0, *y0, *z0;   /* positions at the last build */
    lava_pt_body *body;      /* packed copies for the pair sweep, n + 1 (the sentinel) */
    lava_pt_acc *acc;
    lava_pt_blobs uf;
    uint32_t *comp, *tmp_a, *tmp_b, *tmp_c, *tmp_d;
    uint32_t *contacts;    /* pairs (i, j) of touching particles of different blobs */
    uint32_t contact_count, contact_cap;
    uint64_t *pair_table;  /* LAVA_PT_CONTACT_SET slots: blob pairs that bounced this pass */
    uint32_t *pair_list;   /* the filled slots, in insertion order */
    uint32_t pair_count;
    uint64_t *prev_pairs;  /* sorted blob-id pairs remembered as touching, and when last */
    double *prev_time;
    uint32_t prev_pair_count;
    uint64_t *cur_pairs, *mem_pairs; /* scratch of the blob pass */
    double *mem_time;

    /* Time. */
    double sim_time, since_pass, dropped_time;
    uint64_t substeps_done;
    int warned_dropped;

    /* Counters. */
    uint64_t splits, merges, collisions, outside_found, non_finite_found;

    /* Frame buffers, grown on first use and reused. */
    lava_ball *balls;
    lava_metaball_group *groups;
    lava_diag_point *points;
    lava_diag_line *lines;
    uint32_t line_cap;

    /* Surface tension's scratch (tension.c), grown with the blob count. */
    struct lava_pt_moments *tension_sums;
    struct lava_pt_pull *tension_pull;
    uint32_t tension_cap;

    lava_prng rng;
    lava_kit_profile profile; /* time in each stage since create (step.c) */
};

/* step.c: advances by dt (the host's step), in stable substeps, with a blob pass every
   LAVA_PT_BLOB_INTERVAL simulated seconds. */
void lava_pt_advance(lava_sim *s, double dt);

/* step.c: one substep of h seconds: the stages below, in order, each timed. */
void lava_pt_substep(lava_sim *s, double h);

/* step.c: the stages' names, indexed by LAVA_PT_STAGE_* (get_stats reports them). */
extern const char *const lava_pt_stage_names[LAVA_PT_STAGE_COUNT];

/* neighbours.c: stage 1: the Verlet neighbour list. Rebuilt (cell sort + one cell-list sweep
   with the range widened by a skin) only when some particle has moved more than half the skin
   since the last build: every 3 to 5 substeps in a busy lamp. */
void lava_pt_stage_neighbours(lava_sim *s);

/* neighbours.c: makes the neighbour list hold every pair within the interaction range now,
   rebuilding it (which re-sorts the particles; the contact list is renumbered to match) if
   particles moved too far since the last build. Uses tmp_a. Returns 0, or -1 when the list
   cannot be built (too dense). */
int lava_pt_fresh_neighbours(lava_sim *s);

/* pairs.c: stage 2: forces, heat flow and contacts of every pair closer than the interaction
   range, into acc[] and the contact list. */
void lava_pt_stage_pairs(lava_sim *s, double h);

/* tension.c: stage 3: each free blob's pull towards a drop's shape, added to acc[]. */
void lava_pt_stage_tension(lava_sim *s);
/* tension.c: room for `blobs` blobs' sums; 0, or -1 if out of memory. */
int lava_pt_tension_reserve(lava_sim *s, uint32_t blobs);

/* physics.c: stage 4: buoyancy, the velocity update, drag and the speed cap. */
void lava_pt_stage_body(lava_sim *s, double h);
/* physics.c: stage 5: elastic impulses between touching particles of different blobs. */
void lava_pt_stage_collide(lava_sim *s);
/* physics.c: stage 6: positions from the new velocities (symplectic Euler). */
void lava_pt_stage_move(lava_sim *s, double h);
/* physics.c: stage 7: touching particles of different blobs pushed apart. */
void lava_pt_stage_separate(lava_sim *s);
/* physics.c: stage 8: the glass. */
void lava_pt_stage_walls(lava_sim *s);
/* physics.c: stage 9: temperature (conduction, the bulb, cooling). */
void lava_pt_stage_heat(lava_sim *s, double h);

/* physics.c: recomputes lengths, rates and the stable substep after a parameter change. */
void lava_pt_derive(lava_sim *s);

/* physics.c: puts particle i strictly inside the glass, bouncing its velocity off the wall. */
void lava_pt_contain(lava_sim *s, uint32_t i);

/* physics.c: the neighbour cell list over the bottle, with cells no smaller than `range`
   (which must cover the interaction range plus the skin); invalidates the neighbour list. */
int lava_pt_grid_lay(lava_sim *s, double range);

/* physics.c: 1 if particle i is finite and so far inside the glass (within its height band's
   wall_clear2) that contain() would leave it as it is: most particles; else 0. */
int lava_pt_clear_of_glass(const lava_sim *s, uint32_t i);

/* physics.c: records that particles i and j of different blobs bounced (for collisions). */
void lava_pt_note_bounce(lava_sim *s, uint32_t i, uint32_t j);

/* events.c: recomputes blobs (splits under the split distance, merges of hot touching blobs),
   updates the counters and repairs non-finite particles. Returns 0, or -1 if out of memory.
   The blob pass is the last stage (step.c calls it; it calls physics.c and neighbours.c, and
   they never call it). */
int lava_pt_blob_pass(lava_sim *s, int count_events);

#endif
