/* Determinism against stored values: each backend's lamp (the default theme at its default
   level) and the core's wax surface over it, hashed per seed and compared with tests/ref/.
   `build/tests/test_determinism --write tests/ref/determinism.txt` regenerates the file; do
   that only for a change meant to move the physics or the surface, and say so in its commit. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "geometry.h"
#include "params.h"
#include "plugin.h"
#include "session.h"
#include "stepper.h"
#include "surface.h"
#include "theme.h"

#define REF_PATH LAVA_SOURCE_DIR "/tests/ref/determinism.txt"
#define THEME_PATH LAVA_SOURCE_DIR "/themes/astro.cfg"
#define BACKEND_DIR LAVA_TEST_BUILD_DIR "/backends"
#define CHECKPOINTS 3          /* hashes at 10, 20 and 30 simulated seconds */
#define CHECKPOINT_SECONDS 10.0
#define SURFACE_FRAMES 8       /* frames 1/30 s apart before each checkpoint: the blend runs */

static const char *const backends[] = { "particles", "mesh", "box2d" };
static const uint64_t seeds[] = { 1, 2 };
#define BACKEND_COUNT (sizeof backends / sizeof backends[0])
#define SEED_COUNT (sizeof seeds / sizeof seeds[0])

typedef struct checkpoint { uint64_t physics, surface; } checkpoint;

static void hash_bytes(uint64_t *h, const void *data, size_t n)
{
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        *h ^= p[i];
        *h *= 0x100000001b3ull;
    }
}

static void hash_u64(uint64_t *h, uint64_t v) { hash_bytes(h, &v, sizeof v); }
static void hash_f64(uint64_t *h, double v) { hash_bytes(h, &v, sizeof v); }

/* The statistics field by field (never the struct's padding) and the frame's wax. */
static void hash_physics(uint64_t *h, const lava_stats *st, const lava_frame *f)
{
    hash_f64(h, st->sim_time);
    hash_u64(h, st->blob_count);
    hash_u64(h, st->splits);
    hash_u64(h, st->merges);
    hash_u64(h, st->collisions);
    hash_f64(h, st->wax_centre_height);
    hash_f64(h, st->pool_fraction);
    hash_f64(h, st->highest_wax);
    hash_f64(h, st->mean_speed);
    hash_f64(h, st->mean_temperature);
    hash_u64(h, st->outside_glass);
    hash_u64(h, st->non_finite);
    hash_f64(h, st->pool_dome);
    hash_u64(h, st->substeps);
    for (uint32_t g = 0; g < f->group_count; g++) {
        hash_u64(h, f->groups[g].blob_id);
        hash_u64(h, f->groups[g].ball_count);
        hash_bytes(h, f->groups[g].balls, f->groups[g].ball_count * sizeof(lava_ball));
    }
    for (uint32_t m = 0; m < f->mesh_count; m++) {
        const lava_mesh *mesh = &f->meshes[m];
        hash_u64(h, mesh->blob_id);
        hash_bytes(h, mesh->vertices, mesh->vertex_count * sizeof(lava_vertex));
        hash_bytes(h, mesh->indices, mesh->index_count * sizeof(uint32_t));
    }
}

static void hash_geometry(uint64_t *h, const lava_geometry *g)
{
    hash_bytes(h, g->vertices, g->vertex_count * sizeof(lava_vertex));
    hash_bytes(h, g->indices, g->index_count * sizeof(uint32_t));
}

/* One backend and seed: the lamp as the program opens it (session.h), stepped at the fixed
   physics rate. The surface is hashed on a fixed grid of its own, not the view's, so the
   reference moves only when the physics or the extractor does. */
static void run_lamp(const char *name, uint64_t seed, checkpoint out[CHECKPOINTS])
{
    char err[8192];
    static lava_session session;
    lava_session_config config = {
        .backend_dir = BACKEND_DIR, .quality = LAVA_QUALITY_BACKEND_DEFAULT, .seed = seed,
    };
    if (lava_session_open(&session, &config, THEME_PATH, name, err, sizeof err) != 0)
        fail_msg("%s", err);
    const lava_backend *b = session.backend;
    const lava_param_values *values = &session.values;
    lava_sim *sim = session.sim;
    lava_surface *surface = lava_surface_create();
    assert_non_null(surface);
    lava_geometry wax = {0};
    lava_surface_options so = lava_surface_options_default();
    so.cell_size = values->host[LAVA_HOST_GRID_CELL] > 0 ? values->host[LAVA_HOST_GRID_CELL]
                                                         : 0.25;
    so.threshold = values->host[LAVA_HOST_ISO_THRESHOLD];
    so.blend_time = 0.4;
    lava_demand demand = {
        .struct_size = sizeof demand, .wants = LAVA_WANT_SURFACE,
        .viewport_width = 600, .viewport_height = 900, .bottle_pixels = 700,
        .visible_y0 = 0, .visible_y1 = session.theme.bottle.height, .frame_budget = 1.0 / 30,
    };
    long steps_done = 0;
    const long frame_steps = 4; /* 1/30 s at 120 Hz */
    for (int c = 0; c < CHECKPOINTS; c++) {
        uint64_t ph = 0xcbf29ce484222325ull, sh = 0xcbf29ce484222325ull;
        long end = lround((c + 1) * CHECKPOINT_SECONDS / LAVA_PHYSICS_STEP);
        long frames_from = end - SURFACE_FRAMES * frame_steps;
        for (; steps_done < end; steps_done++) {
            b->step(sim, LAVA_PHYSICS_STEP);
            if (steps_done + 1 > frames_from && (end - steps_done - 1) % frame_steps == 0) {
                lava_frame f = {.struct_size = sizeof f};
                b->fill_frame(sim, &demand, &f);
                so.time = (steps_done + 1) * LAVA_PHYSICS_STEP;
                lava_surface_report report;
                lava_surface_build(surface, f.groups, f.group_count, &so, &wax, &report);
                hash_geometry(&sh, &wax);
            }
        }
        lava_stats st = {.struct_size = sizeof st};
        if (b->get_stats)
            b->get_stats(sim, &st);
        lava_frame f = {.struct_size = sizeof f};
        b->fill_frame(sim, &demand, &f);
        hash_physics(&ph, &st, &f);
        out[c].physics = ph;
        out[c].surface = sh;
    }
    lava_geometry_free(&wax);
    lava_surface_destroy(surface);
    lava_session_close(&session);
}

static void format_line(char *line, size_t n, const char *name, uint64_t seed, int c,
                        const checkpoint *cp)
{
    snprintf(line, n, "%s seed %" PRIu64 " at %.0f s: physics %016" PRIx64 " surface %016"
             PRIx64, name, seed, (c + 1) * CHECKPOINT_SECONDS, cp->physics, cp->surface);
}

static int write_reference(const char *path)
{
    FILE *f = fopen(path, "w");
    if (!f) {
        perror(path);
        return 1;
    }
    fprintf(f, "# tests/test_determinism.c: each backend's lamp (theme astro, default level)\n"
               "# and the core's surface over it. Regenerate with\n"
               "#   make && build/tests/test_determinism --write tests/ref/determinism.txt\n");
    for (size_t b = 0; b < BACKEND_COUNT; b++)
        for (size_t s = 0; s < SEED_COUNT; s++) {
            checkpoint cp[CHECKPOINTS];
            run_lamp(backends[b], seeds[s], cp);
            for (int c = 0; c < CHECKPOINTS; c++) {
                char line[256];
                format_line(line, sizeof line, backends[b], seeds[s], c, &cp[c]);
                fprintf(f, "%s\n", line);
            }
        }
    return fclose(f) == 0 ? 0 : 1;
}

/* Whether the reference file holds exactly this line. */
static int reference_has(const char *line)
{
    FILE *f = fopen(REF_PATH, "r");
    if (!f)
        fail_msg("cannot read %s", REF_PATH);
    char buf[512];
    int found = 0;
    while (!found && fgets(buf, sizeof buf, f)) {
        buf[strcspn(buf, "\n")] = '\0';
        found = strcmp(buf, line) == 0;
    }
    fclose(f);
    return found;
}

static void check_backend(const char *name)
{
    for (size_t s = 0; s < SEED_COUNT; s++) {
        checkpoint cp[CHECKPOINTS];
        run_lamp(name, seeds[s], cp);
        for (int c = 0; c < CHECKPOINTS; c++) {
            char line[256];
            format_line(line, sizeof line, name, seeds[s], c, &cp[c]);
            if (!reference_has(line))
                fail_msg("not in %s: %s (a change moved the lamp or its surface)", REF_PATH,
                         line);
        }
    }
}

static void test_particles(void **state) { (void)state; check_backend("particles"); }
static void test_mesh(void **state) { (void)state; check_backend("mesh"); }
static void test_box2d(void **state) { (void)state; check_backend("box2d"); }

int main(int argc, char **argv)
{
    if (argc == 3 && strcmp(argv[1], "--write") == 0)
        return write_reference(argv[2]);
    if (argc != 1) {
        fprintf(stderr, "usage: %s [--write FILE]\n", argv[0]);
        return 2;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_particles),
        cmocka_unit_test(test_mesh),
        cmocka_unit_test(test_box2d),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
