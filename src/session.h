/* One running lamp: theme -> parameters -> plugin -> simulation -> demand -> wax surface ->
   scene. The one way the program, the benchmark and the tests open a lamp and make a frame. */
#ifndef LAVA_SESSION_H
#define LAVA_SESSION_H

#include <stddef.h>
#include <stdint.h>

#include "camera.h"
#include "cli.h"
#include "lamp_light.h"
#include "lathe.h"
#include "lavalamp/backend.h"
#include "params.h"
#include "plugin.h"
#include "scene.h"
#include "surface.h"
#include "theme.h"

/* How much wider than a backend's ball the wax's field reaches (lava_surface_options.
   support_scale): 2.4 balls' supports (5.3 particle spacings for the particles backend) is
   where single particles stop showing as bumps in a 600x900 frame; wider rounds off the
   wax's own shapes (a neck, a column's head) and costs more. */
#define LAVA_SESSION_WAX_SUPPORT 2.4

/* ... and never narrower than this times the cube root of the lamp's wax volume (2.5 cm in
   the default lamp: its default level's support): the wax is smooth at the scale of the
   wax, so more, finer particles model it more closely without showing more of their own
   grain (lava_session_wax_support). */
#define LAVA_SESSION_WAX_SCALE 0.46

/* The support_scale for balls of `ball_radius` cm in a lamp of `wax_volume` cm^3: the wider
   of the two above, within the extractor's range. */
double lava_session_wax_support(double ball_radius, double wax_volume);

/* A planar backend's wax, swept round (docs/ARCHITECTURE.md, "2D backends"), is a few smooth
   rounded masses: it is surfaced at cells 1.4 times the view's (7 px: still lit per vertex),
   a small blob at cells of half its radius, not a third (a blob 15 px in radius then departs
   from its polygon by under half a pixel). */
#define LAVA_SESSION_PLANAR_CELL_SCALE 1.4
#define LAVA_SESSION_PLANAR_CELLS_PER_RADIUS 2.0

/* What the user asked of the lamp beyond the theme and the backend. */
typedef struct lava_session_config {
    const char *backend_dir;       /* searched first for backends; NULL: the usual places */
    lava_quality quality;          /* LAVA_QUALITY_BACKEND_DEFAULT: the backend's own */
    const lava_setting *sets;      /* --set and the shorthands, in command-line order */
    int set_count;
    long count;                    /* --count: the amount of wax, clamped; 0: none */
    double amount;                 /* --amount: the level's amount times this; 0: none */
    uint64_t seed;
    lava_warn_fn *warn;            /* warnings (theme keys, clamps); NULL: silent */
    lava_warn_fn *note;            /* the surface's once-per-run notes; NULL: silent */
    void *user;                    /* passed to warn and note */
} lava_session_config;

typedef struct lava_session {
    lava_session_config config;
    lava_theme theme;
    lava_plugin plugin;
    const lava_backend *backend;   /* &plugin.backend once a backend is loaded, else NULL */
    lava_param_values values;      /* resolved by lava_session_start */
    lava_lamp lamp;                /* the theme's lamp as physics sees it */
    lava_sim *sim;
    double sim_time;               /* simulated seconds since the simulation started */

    /* The lamp drawn around the wax, rebuilt when the theme changes (serial then grows). */
    lava_lamp_geometry lamp_geometry;
    unsigned lamp_serial;

    /* The last frame: the backend's, and the wax made from it (its meshes first, then the
       surface of its metaball groups from surface_first on). */
    lava_surface *surface;
    lava_frame frame;
    lava_geometry wax;
    uint32_t surface_first;
    double surface_cell;           /* cm, the cell the surface last used */
    uint32_t surface_said;         /* LAVA_SURFACE_* notes already given */
    /* Non-NULL: each frame's wax fields are recorded here too (the ray tracer's wax). */
    lava_surface_fields *fields;
} lava_session;

/* Zeroes the session and keeps a copy of config (its pointers must outlive the session). */
void lava_session_init(lava_session *s, const lava_session_config *config);

/* Finds and loads a theme by name or path into s->theme. Returns 0, or -1 with err set. */
int lava_session_load_theme(lava_session *s, const char *name_or_path, char *err, size_t n);

/* Finds and loads a backend by name into s->plugin (any loaded one is closed first, with its
   simulation). Returns 0, or -1 with err naming each path tried. */
int lava_session_load_backend(lava_session *s, const char *name, char *err, size_t n);

/* Resolves the parameters (defaults < level < theme < --count < --set) for the loaded theme
   and backend and creates the simulation from the seed; the previous simulation, if any, is
   left to the caller. Returns 0, 1 (the theme or backend is at fault) or 2 (the command
   line is), with err set. */
int lava_session_start(lava_session *s, char *err, size_t n);

/* A fresh simulation from the seed with the parameters already resolved (a restart), or
   NULL with err set. */
lava_sim *lava_session_new_sim(const lava_session *s, char *err, size_t n);

/* The whole path at once, for the benchmark and tests: init, the theme (name or path), the
   backend (NULL: the theme's), start, and the surface and lamp geometry. Returns 0, 1 or 2
   as lava_session_start, with err set; on failure the session is closed. */
int lava_session_open(lava_session *s, const lava_session_config *config, const char *theme,
                      const char *backend, char *err, size_t n);

/* Frees everything the session holds (a zeroed session is fine). */
void lava_session_close(lava_session *s);

/* Creates the surface extractor if there is none. Returns 0, or -1 when out of memory. */
int lava_session_ensure_surface(lava_session *s);

/* Rebuilds the lamp's geometry for the current theme. Returns 0, or -1 when out of memory. */
int lava_session_rebuild_lamp(lava_session *s);

/* The lamp the backend models, from the theme, in the room --set room_temperature asks for
   (else the theme's). */
void lava_session_make_lamp(lava_session *s);

/* Advances the simulation by one physics step of dt simulated seconds. */
void lava_session_step(lava_session *s, double dt);

/* Fills stats from the backend (zeroed, struct_size set). Returns 0, or -1 if the backend
   keeps none. */
int lava_session_stats(const lava_session *s, lava_stats *stats);

/* The camera a fresh view of this lamp starts with in a width x height image. */
void lava_session_camera(const lava_session *s, int width, int height, lava_camera *cam);

/* What a frame of this view asks of the backend: the glass's projected height, the part of
   it on screen (with a margin) and the frame budget of `rate` frames a second. wants is left
   to the caller. */
void lava_session_view_demand(const lava_session *s, const lava_camera *cam, int width,
                              int height, double rate, lava_demand *demand);

/* The wax of s->frame made with another extractor into another list, as the session's own
   frames make it (the benchmark keeps a second surface for its volume
   samples, whose blending must not disturb the frames'). blend: 1 blends merges and splits
   across the extractor's calls as the program's frames do; 0 makes each call stand alone
   (samples seconds apart, where a blend could only ever show its first frame). Writes the
   options used and the report, and returns the index where the surface's triangles start
   in out. */
uint32_t lava_session_wax_into(const lava_session *s, lava_surface *surface,
                               const lava_demand *demand, double surface_scale, int blend,
                               lava_geometry *out, lava_surface_options *so,
                               lava_surface_report *report);

/* The backend's frame for demand, into s->frame, without its wax (the bench's statistics
   samples; lava_session_make_view_frame makes both). */
void lava_session_fill_frame(lava_session *s, const lava_demand *demand);

/* A 2D backend's wax lies in z = 0: a view starts square-on to that plane (the user may still
   turn the lamp and see the slab edge-on; nothing is hidden). Turns cam when s->frame is
   planar and *planar_view (the view's memory of it, 0 for a fresh view) says it has not yet;
   returns 1 if it turned. */
int lava_session_face_planar(const lava_session *s, lava_camera *cam, int *planar_view);

/* The program's frame of a view: the backend's frame for demand; when planar_view is not
   NULL, a planar frame may turn cam square-on (lava_session_face_planar) and the demand is
   then taken again for the turned view (its wants kept); then the wax, into s->wax: the
   backend's meshes, then the surface of its metaball groups at the view's cell (widened by
   surface_scale unless grid_cell is set), blended across frames and pressed against the
   glass. */
void lava_session_make_view_frame(lava_session *s, lava_camera *cam, int *planar_view,
                                  int width, int height, double rate, lava_demand *demand,
                                  double surface_scale);

/* Pixels on screen that one cell of the last surface spans in this view (0 for a backend's
   own meshes). */
float lava_session_cell_pixels(const lava_session *s, const lava_demand *demand,
                               const lava_camera *cam, int height);

/* The scene of the lamp with `wax` in it, seen by cam, without diagnostics or overlay text
   (the caller adds those). */
void lava_session_scene(const lava_session *s, const lava_camera *cam, const lava_geometry *wax,
                        float wax_cell_pixels, lava_scene *scene);

/* The scene's look; for the lit look, the bulb's light past its wax, built into `light`
   (kept by the caller from frame to frame) and pointed at by the scene. */
void lava_session_scene_look(const lava_session *s, lava_look look, lava_lamp_light *light,
                             lava_scene *scene);

#endif
