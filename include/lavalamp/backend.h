/* lavalamp backend ABI: everything a simulation plugin sees and implements.
   A backend is a shared object exporting one `lava_backend` descriptor named LAVA_BACKEND_SYMBOL. */
#ifndef LAVALAMP_BACKEND_H
#define LAVALAMP_BACKEND_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ABI law: a new major breaks every plugin; a new minor only appends fields at the end of a
   struct (the host reads a field only when the plugin's struct_size covers it). */
#define LAVA_ABI_MAJOR 1
#define LAVA_ABI_MINOR 5

/* The one symbol a backend exports: `const lava_backend lava_backend_entry = {...};` */
#define LAVA_BACKEND_SYMBOL "lava_backend_entry"

#if defined(__GNUC__)
#define LAVA_EXPORT __attribute__((visibility("default")))
#else
#define LAVA_EXPORT
#endif

/* ---- Self-described parameters ---------------------------------------------------------- */

typedef enum lava_param_type {
    LAVA_PARAM_FLOAT = 0, /* any value in [min, max] */
    LAVA_PARAM_INT = 1,   /* whole numbers in [min, max] */
    LAVA_PARAM_BOOL = 2   /* 0 or 1 */
} lava_param_type;

typedef struct lava_param_desc {
    const char *key;      /* lower_snake_case, used by --set key=value and theme files */
    const char *help;     /* one line, with the unit */
    lava_param_type type;
    double min, max;      /* inclusive range; the host refuses values outside it */
    double def;           /* default, inside the range */
    int live;             /* 1 if set_param may change it while running */
} lava_param_desc;

/* ---- Parameter roles (ABI 1.4) ------------------------------------------------------------ */

/* What the host does with a parameter beyond --set and themes. The host names no backend
   parameter itself: it finds the one playing a role through lava_backend.role_keys. */
typedef enum lava_param_role {
    LAVA_ROLE_AMOUNT = 0,          /* pieces of wax (an int): --count, and the report's -P */
    LAVA_ROLE_SUBSTEPS = 1,        /* live, not bool: the least substeps each 1/120 s step
                                      takes; the frame budget lowers it toward its minimum
                                      when frames run late, and the benchmark's convergence
                                      study raises it (step = 1/120 s / value) */
    LAVA_ROLE_BOND_STRENGTH = 2,   /* the report's -B */
    LAVA_ROLE_SPLIT_DISTANCE = 3,  /* the report's -D */
    LAVA_ROLE_STEP_RATE = 4,       /* live, not bool: for an engine that steps at a fixed rate
                                      of its own, the least steps per simulated second, Hz
                                      (step = 1 / value); the budget and the benchmark use it
                                      as they use substeps. A backend gives one of the two */
    LAVA_ROLE_COUNT                /* appended to, never reordered */
} lava_param_role;

/* ---- The lamp as physics sees it (units: centimetres, seconds, watts) -------------------- */

#define LAVA_BOTTLE_MAX_DEGREE 8

/* The glass runs from y = 0 (its bottom, on the base) to y = height, axis along +y through
   x = z = 0. Inner radius r(y) = sum coeff[i] * t^i with t = y / height in [0, 1]. */
typedef struct lava_bottle {
    double height;
    int degree;
    double coeff[LAVA_BOTTLE_MAX_DEGREE + 1];
    double min_radius, max_radius; /* over the whole height, computed by the host */
} lava_bottle;

/* Inner radius of the glass at height y (clamped to the glass). */
static inline double lava_bottle_radius(const lava_bottle *b, double y)
{
    double t = b->height > 0.0 ? y / b->height : 0.0;
    if (t < 0.0) t = 0.0;
    if (t > 1.0) t = 1.0;
    double r = 0.0;
    for (int i = b->degree; i >= 0; i--)
        r = r * t + b->coeff[i];
    return r;
}

typedef struct lava_lamp {
    size_t struct_size;       /* sizeof(lava_lamp) of the host */
    lava_bottle bottle;
    double wax_fraction;      /* wax volume / bottle volume, (0, 0.5] */
    double wax_volume;        /* cm^3, derived by the host from the above */
    double bulb_power;        /* W */
    /* ABI 1.5: the room's temperature, C (a host that is older sizes the struct without it:
       read it through lava_kit_room_shift, which takes such a lamp for a room at
       LAVA_KIT_ROOM_REFERENCE). */
    double room_temperature;
} lava_lamp;

/* ---- What the host asks for each frame ---------------------------------------------------- */

enum {
    LAVA_WANT_SURFACE = 1u << 0,     /* wax geometry (metaball groups or meshes) */
    LAVA_WANT_DIAGNOSTICS = 1u << 1  /* points, lines and boxes of the diagnostic view */
};

typedef struct lava_demand {
    size_t struct_size;
    uint32_t wants;               /* LAVA_WANT_* bits; 0 = physics only, fill nothing */
    int viewport_width, viewport_height; /* pixels */
    double bottle_pixels;         /* projected height of the glass on screen, pixels */
    double visible_y0, visible_y1;/* part of the glass on screen, cm (y range) */
    double frame_budget;          /* seconds per frame the host aims for */
} lava_demand;

/* ---- What a backend hands to the renderer ------------------------------------------------- */

typedef struct lava_ball {
    float x, y, z;        /* centre, cm */
    float radius;         /* support radius of its field, cm */
    float temperature;    /* 0 = cold wax, 1 = hottest (drives colour and glow) */
} lava_ball;

/* One blob drawn as an isosurface of its own field (blobs never blend into each other). */
typedef struct lava_metaball_group {
    const lava_ball *balls;
    uint32_t ball_count;
    uint32_t blob_id;     /* stable across frames while the blob exists */
} lava_metaball_group;

typedef struct lava_vertex {
    float position[3];    /* cm */
    float normal[3];      /* unit, outward */
    float temperature;    /* 0..1 */
} lava_vertex;

/* One blob as a closed triangle mesh, counter-clockwise seen from outside. */
typedef struct lava_mesh {
    const lava_vertex *vertices;
    uint32_t vertex_count;
    const uint32_t *indices;  /* 3 per triangle */
    uint32_t index_count;
    uint32_t blob_id;
} lava_mesh;

typedef struct lava_diag_point { float position[3]; float size; float rgb[3]; } lava_diag_point;
typedef struct lava_diag_line { float a[3], b[3]; float rgb[3]; } lava_diag_line;
typedef struct lava_diag_box { float min[3], max[3]; float rgb[3]; } lava_diag_box;

enum {
    LAVA_FRAME_PLANAR = 1u << 0  /* everything lies in the plane z = 0 (a 2D backend) */
};

/* Filled by fill_frame. All arrays belong to the backend and stay valid until its next
   step, fill_frame, set_param or destroy call. Unused arrays are NULL with count 0. */
typedef struct lava_frame {
    size_t struct_size;
    uint32_t flags;
    const lava_metaball_group *groups; uint32_t group_count;
    const lava_mesh *meshes;           uint32_t mesh_count;
    const lava_diag_point *points;     uint32_t point_count;
    const lava_diag_line *lines;       uint32_t line_count;
    const lava_diag_box *boxes;        uint32_t box_count;
    double sim_time;                   /* simulated seconds since create */
} lava_frame;

/* ---- Creation ------------------------------------------------------------------------------- */

typedef struct lava_create_info {
    size_t struct_size;
    const lava_lamp *lamp;
    const double *params;      /* one value per descriptor parameter, in order, already
                                  validated against type and range by the host */
    uint64_t seed;             /* same seed, same lamp: physics is deterministic */
} lava_create_info;

typedef struct lava_sim lava_sim; /* opaque to the host */

/* Running totals and a snapshot of the lamp, for --stats and tests. Counters count events
   since create; heights in cm. A backend sets what it can and leaves the rest at 0. */
/* One named stage of a backend's step (its step file's pipeline, as Box2D's step is) and the
   time spent in it since create. */
#define LAVA_STATS_MAX_STAGES 12
typedef struct lava_stage_time {
    const char *name;         /* static, lower_snake_case: "neighbours", "forces"... */
    double seconds;           /* monotonic wall time inside the stage */
} lava_stage_time;

typedef struct lava_stats {
    size_t struct_size;
    double sim_time;          /* simulated seconds since create */
    uint32_t blob_count;      /* blobs now, the pool included */
    uint64_t splits;          /* a blob became two or more */
    uint64_t merges;          /* two blobs became one */
    uint64_t collisions;      /* blob-blob contacts that bounced */
    double wax_centre_height; /* mass-weighted mean height of all wax */
    double pool_fraction;     /* share of wax mass in the blob resting on the bottom */
    double highest_wax;       /* top of the highest wax */
    double mean_speed;        /* cm/s, mass-weighted */
    double mean_temperature;  /* 0..1 */
    uint64_t outside_glass;   /* wax elements found outside the glass (must stay 0) */
    uint64_t non_finite;      /* non-finite values found (must stay 0) */
    /* ABI 1.1; a 1.0 plugin never writes past non_finite, so the host's zero stays. */
    double pool_dome;         /* top of the pool near the axis minus near the glass, cm:
                                 the heated pool domes before its first column rises */
    /* ABI 1.2; a 1.0 or 1.1 plugin leaves the host's zero. */
    uint64_t substeps;        /* integrator substeps since create: each 1/120 s step takes one
                                 or more, as its stability bound needs, so cost per substep
                                 can be measured honestly */
    /* ABI 1.4; an older plugin leaves the host's zero. */
    uint32_t stage_count;     /* stages filled, at most LAVA_STATS_MAX_STAGES, in step order */
    lava_stage_time stages[LAVA_STATS_MAX_STAGES];
} lava_stats;

/* ---- Quality levels (ABI 1.1) ---------------------------------------------------------------- */

/* One parameter of a quality preset: a key of the backend's own table or a host parameter
   (grid_cell, iso_threshold), and its value inside that parameter's range. */
typedef struct lava_preset_value {
    const char *key;
    double value;
} lava_preset_value;

/* What one --quality level sets. The host applies it over the descriptor defaults and under
   the theme's parameters and --set; keys it does not list keep their defaults. */
typedef struct lava_quality_preset {
    const char *name;                  /* "low", "medium", "high" or "ultra" */
    const lava_preset_value *values;
    uint32_t value_count;
} lava_quality_preset;

/* ---- The descriptor ------------------------------------------------------------------------- */

typedef struct lava_backend {
    uint32_t abi_major;        /* LAVA_ABI_MAJOR the plugin was built with */
    uint32_t abi_minor;        /* LAVA_ABI_MINOR the plugin was built with */
    size_t struct_size;        /* sizeof(lava_backend) the plugin was built with */
    const char *name;          /* as given to --backend, same as the file name without .so */
    const char *description;   /* one line */
    const lava_param_desc *params;
    uint32_t param_count;

    /* Builds a lamp at rest (wax pooled and cold). On failure returns NULL and writes a
       one-line reason into err (naming the parameter and its allowed range if that is it). */
    lava_sim *(*create)(const lava_create_info *info, char *err, size_t err_size);

    /* Advances the simulation by dt simulated seconds (the host passes its fixed physics
       step, 0 < dt <= 0.1). Must stay finite and inside the glass for any dt in that range. */
    void (*step)(lava_sim *sim, double dt);

    /* Describes the current state for the renderer, honouring demand->wants. The host hands
       over a zeroed frame with struct_size set, so a backend fills only what it has. */
    void (*fill_frame)(lava_sim *sim, const lava_demand *demand, lava_frame *frame);

    /* Optional (NULL if none is live): changes parameter `index` while running. Returns 0,
       or -1 with a reason in err. The host has already checked the range. */
    int (*set_param)(lava_sim *sim, uint32_t index, double value, char *err, size_t err_size);

    void (*destroy)(lava_sim *sim);

    /* Optional: fills stats (the host sets struct_size and zeroes the rest first). */
    void (*get_stats)(lava_sim *sim, lava_stats *stats);

    /* ABI 1.1, optional (NULL/0: every level runs at the defaults): the --quality levels,
       each named once. A level the table lacks also runs at the defaults. */
    const lava_quality_preset *presets;
    uint32_t preset_count;

    /* ABI 1.3, optional (NULL: "medium"): the level that runs without --quality, one of the
       presets' names. It should be the benchmark's pick for this backend: the cheapest level
       close enough to ultra (docs/BENCHMARKS.md). */
    const char *default_quality;

    /* ABI 1.4, optional (NULL/0: no roles): the key of the parameter playing each
       lava_param_role, indexed by role; role_count entries, each NULL (no such parameter) or
       a key of `params`. The loader refuses a key the table lacks, an amount that is not an
       int and a substeps knob that is not live. */
    const char *const *role_keys;
    uint32_t role_count;
} lava_backend;

#ifdef __cplusplus
}
#endif

#endif
