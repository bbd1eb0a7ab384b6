/* The bench's scene: the default theme opened through the program's own session (session.h),
   stepped and drawn as the program does it, so the benchmarked frame is the one that ships. */
#include "bench.h"

#include <math.h>
#include <string.h>

#include "camera.h"
#include "stepper.h"

int bench_scene_open(lava_session *s, const char *backend, lava_quality quality,
                     const bench_set *sets, int set_count, uint64_t seed, char *err, size_t n)
{
    lava_setting settings[LAVA_CLI_MAX_SETS];
    if (set_count > LAVA_CLI_MAX_SETS)
        set_count = LAVA_CLI_MAX_SETS;
    for (int i = 0; i < set_count; i++) {
        memset(&settings[i], 0, sizeof settings[i]);
        snprintf(settings[i].key, sizeof settings[i].key, "%s", sets[i].key);
        snprintf(settings[i].value, sizeof settings[i].value, "%.17g", sets[i].value);
        snprintf(settings[i].origin, sizeof settings[i].origin, "bench %s=%g", sets[i].key,
                 sets[i].value);
    }
    lava_session_config config = {
        .quality = quality,
        .sets = settings,
        .set_count = set_count,
        .seed = seed,
    };
    if (lava_session_open(s, &config, LAVA_DEFAULT_THEME, backend, err, n) != 0)
        return -1;
    /* The settings are resolved; nothing reads them again. */
    s->config.sets = NULL;
    s->config.set_count = 0;
    return 0;
}

void bench_scene_close(lava_session *s)
{
    lava_session_close(s);
}

void bench_scene_run(lava_session *s, double seconds)
{
    long steps = lround(seconds / LAVA_PHYSICS_STEP);
    for (long i = 0; i < steps; i++) {
        lava_session_step(s, LAVA_PHYSICS_STEP);
        /* Once a simulated second, so a finished accuracy run's core is soon given the next
           (a wait4 that finds nothing costs microseconds). */
        if (i % 120 == 119)
            bench_poll();
    }
}

int bench_scene_set(lava_session *s, const char *key, double value)
{
    const lava_backend *b = s->backend;
    int i = lava_params_index(b->params, b->param_count, key);
    char err[512];
    if (i < 0 || !b->set_param || lava_params_check(&b->params[i], value, err, sizeof err) != 0)
        return -1;
    return b->set_param(s->sim, (uint32_t)i, value, err, sizeof err);
}

void bench_view_demand(const lava_session *s, uint32_t wants, lava_demand *demand)
{
    lava_camera cam;
    lava_session_camera(s, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, &cam);
    lava_session_view_demand(s, &cam, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, BENCH_FRAME_RATE,
                             demand);
    demand->wants = wants;
}

void bench_view_init(const lava_session *s, bench_view *v)
{
    lava_session_camera(s, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT, &v->camera);
    v->planar_view = 0;
    lava_session_view_demand(s, &v->camera, BENCH_FRAME_WIDTH, BENCH_FRAME_HEIGHT,
                             BENCH_FRAME_RATE, &v->demand);
    v->demand.wants = LAVA_WANT_SURFACE;
}

void bench_scene_frame(lava_session *s, bench_view *v)
{
    lava_session_make_view_frame(s, &v->camera, &v->planar_view, BENCH_FRAME_WIDTH,
                                 BENCH_FRAME_HEIGHT, BENCH_FRAME_RATE, &v->demand, 1.0);
}
