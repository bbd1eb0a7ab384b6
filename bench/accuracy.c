/* Accuracy against ultra: long runs that compare distributions (wax heights, blob rise and fall
   speeds, blob counts), the invariants and the enclosed volume, and the short-horizon
   trajectory error for halving step sizes. The runs are independent processes (fork), `jobs`
   at a time, writing into shared memory, because they are the bulk of the benchmark's time. */
#include "bench.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include "geometry.h"
#include "stepper.h"
#include "surface.h"

#define HEIGHT_BINS 2048
#define SPEED_BINS 4096
#define SPEED_MAX 20.0              /* cm/s; faster blobs land in the last bin */
#define VOLUME_EVERY 20             /* samples between enclosed-volume measurements */
#define CONV_MAX_POINTS 65536       /* diagnostic points kept per convergence run */
#define CONV_HORIZON 1.0            /* simulated seconds from the shared initial state */

typedef struct hist {
    double lo, width;
    double w[SPEED_BINS];   /* the larger of the two sizes; heights use HEIGHT_BINS */
    int bins;
    double total;
} hist;

typedef struct longrun_job {
    int backend, level;
    uint64_t seed;
    int ok;
    hist height, rise, fall;
    double blob_sum, samples, volume_sum, volume_samples;
    uint64_t outside, non_finite;
} longrun_job;

typedef struct conv_job {
    int backend, index;        /* index < halvings: tested; == halvings: the reference */
    double knob_value, step;
    int ok;
    uint32_t points;
    float pos[3 * CONV_MAX_POINTS];
} conv_job;

static void hist_init(hist *h, double lo, double hi, int bins)
{
    memset(h, 0, sizeof *h);
    h->lo = lo;
    h->bins = bins;
    h->width = (hi - lo) / bins;
}

static void hist_add(hist *h, double x, double weight)
{
    if (!isfinite(x) || !(weight > 0))
        return;
    int i = (int)floor((x - h->lo) / h->width);
    i = i < 0 ? 0 : i >= h->bins ? h->bins - 1 : i;
    h->w[i] += weight;
    h->total += weight;
}

static double hist_mean(const hist *h)
{
    double m = 0;
    for (int i = 0; i < h->bins; i++)
        m += (h->lo + (i + 0.5) * h->width) * h->w[i];
    return h->total > 0 ? m / h->total : NAN;
}

/* Wasserstein-1 between two distributions on the same bins: the area between their CDFs. */
static double hist_w1(const hist *a, const hist *b)
{
    if (!(a->total > 0) || !(b->total > 0))
        return NAN;
    double ca = 0, cb = 0, w = 0;
    for (int i = 0; i < a->bins; i++) {
        ca += a->w[i] / a->total;
        cb += b->w[i] / b->total;
        w += fabs(ca - cb) * a->width;
    }
    return w;
}

/* ---- Long runs ------------------------------------------------------------------------------ */

typedef struct blob_sample {
    uint32_t id;
    double y, mass;
} blob_sample;

static int by_id(const void *a, const void *b)
{
    uint32_t x = ((const blob_sample *)a)->id, y = ((const blob_sample *)b)->id;
    return x < y ? -1 : x > y;
}

/* The frame's blobs (centroid height and share of the wax) and its wax heights. */
static uint32_t frame_blobs(const lava_frame *f, blob_sample *out, uint32_t max, hist *height)
{
    uint32_t n = 0;
    double balls = 0;
    for (uint32_t g = 0; g < f->group_count; g++)
        balls += f->groups[g].ball_count;
    for (uint32_t g = 0; g < f->group_count && n < max; g++) {
        const lava_metaball_group *gr = &f->groups[g];
        if (!gr->ball_count)
            continue;
        double sy = 0;
        for (uint32_t i = 0; i < gr->ball_count; i++) {
            sy += gr->balls[i].y;
            hist_add(height, gr->balls[i].y, 1.0 / balls);
        }
        out[n++] = (blob_sample){gr->blob_id, sy / gr->ball_count, gr->ball_count / balls};
    }
    double total = 0;
    for (uint32_t m = 0; m < f->mesh_count; m++)
        total += fabs(bench_geometry_volume(f->meshes[m].vertices, f->meshes[m].indices,
                                            f->meshes[m].index_count, NULL));
    for (uint32_t m = 0; m < f->mesh_count && n < max && total > 0; m++) {
        const lava_mesh *me = &f->meshes[m];
        double c[3];
        double v = fabs(bench_geometry_volume(me->vertices, me->indices, me->index_count, c));
        if (!me->vertex_count || !(v > 0))
            continue;
        /* Each vertex stands for an equal share of its blob's volume. */
        for (uint32_t i = 0; i < me->vertex_count; i++)
            hist_add(height, me->vertices[i].position[1], v / total / me->vertex_count);
        out[n++] = (blob_sample){me->blob_id, c[1], v / total};
    }
    return n;
}

static double surface_volume(lava_surface *surf, const bench_scene *s, const lava_frame *f,
                             lava_geometry *g)
{
    if (f->mesh_count) {
        double v = 0;
        for (uint32_t m = 0; m < f->mesh_count; m++)
            v += bench_geometry_volume(f->meshes[m].vertices, f->meshes[m].indices,
                                       f->meshes[m].index_count, NULL);
        return v;
    }
    lava_demand d;
    bench_view_demand(s, LAVA_WANT_SURFACE, &d);
    lava_surface_options so = bench_surface_options(s, &d);
    if (lava_surface_build(surf, f->groups, f->group_count, &so, g, NULL) != 0)
        return NAN;
    return bench_geometry_volume(g->vertices, g->indices, g->index_count, NULL);
}

static void run_longrun(const bench_config *c, const char *name, longrun_job *j)
{
    bench_scene s;
    char err[8192];
    if (bench_scene_open(&s, name, (lava_quality)j->level, NULL, 0, j->seed, err,
                         sizeof err) != 0) {
        bench_progress("%s %s: %s", name, lava_cli_quality_name((lava_quality)j->level), err);
        return;
    }
    hist_init(&j->height, 0, s.theme.bottle.height, HEIGHT_BINS);
    hist_init(&j->rise, 0, SPEED_MAX, SPEED_BINS);
    hist_init(&j->fall, 0, SPEED_MAX, SPEED_BINS);
    enum { MAX_BLOBS = 1 << 16 };
    blob_sample *prev = malloc(MAX_BLOBS * sizeof *prev), *cur = malloc(MAX_BLOBS * sizeof *cur);
    lava_surface *surf = lava_surface_create();
    lava_geometry geo = {0};
    if (!prev || !cur || !surf) {
        free(prev);
        free(cur);
        lava_surface_destroy(surf);
        bench_scene_close(&s);
        return;
    }
    uint32_t n_prev = 0;
    lava_demand demand;
    bench_view_demand(&s, LAVA_WANT_SURFACE, &demand);
    long samples = lround(c->long_run / c->sample_every), skip = lround(c->long_skip /
                                                                           c->sample_every);
    for (long k = 1; k <= samples; k++) {
        bench_scene_run(&s, c->sample_every);
        if (k < skip)
            continue;
        lava_frame f;
        memset(&f, 0, sizeof f);
        f.struct_size = sizeof f;
        s.plugin.backend.fill_frame(s.sim, &demand, &f);
        uint32_t n = frame_blobs(&f, cur, MAX_BLOBS, &j->height);
        /* The pool (the largest blob) is not a rising or falling blob. */
        uint32_t pool = 0;
        for (uint32_t i = 1; i < n; i++)
            if (cur[i].mass > cur[pool].mass)
                pool = i;
        if (n)
            cur[pool].id = UINT32_MAX;
        qsort(cur, n, sizeof *cur, by_id);
        for (uint32_t i = 0; i < n && k > skip; i++) {
            if (cur[i].id == UINT32_MAX)
                continue;
            blob_sample *p = bsearch(&cur[i], prev, n_prev, sizeof *prev, by_id);
            if (!p)
                continue;
            double v = (cur[i].y - p->y) / c->sample_every;
            hist_add(v >= 0 ? &j->rise : &j->fall, fabs(v), cur[i].mass);
        }
        memcpy(prev, cur, n * sizeof *cur);
        n_prev = n;

        lava_stats st;
        memset(&st, 0, sizeof st);
        st.struct_size = sizeof st;
        if (s.plugin.backend.get_stats)
            s.plugin.backend.get_stats(s.sim, &st);
        j->blob_sum += s.plugin.backend.get_stats ? st.blob_count : n;
        j->samples++;
        if (st.outside_glass > j->outside)
            j->outside = st.outside_glass;
        if (st.non_finite > j->non_finite)
            j->non_finite = st.non_finite;
        /* A planar backend's wax is a slab in z = 0: it has no volume to compare. */
        if ((k - skip) % VOLUME_EVERY == 0 && !(f.flags & LAVA_FRAME_PLANAR)) {
            double v = surface_volume(surf, &s, &f, &geo);
            if (isfinite(v) && s.lamp.wax_volume > 0) {
                j->volume_sum += v / s.lamp.wax_volume;
                j->volume_samples++;
            }
        }
    }
    j->ok = 1;
    lava_geometry_free(&geo);
    lava_surface_destroy(surf);
    free(prev);
    free(cur);
    bench_scene_close(&s);
}

/* ---- Convergence ---------------------------------------------------------------------------- */

/* The parameter that forces a backend's step size: least substeps per 1/120 s, or a step rate. */
static const char *step_knob(const lava_backend *b, double *base, double *step_of_one)
{
    if (lava_params_index(b->params, b->param_count, "substeps") >= 0) {
        *base = 1;
        *step_of_one = LAVA_PHYSICS_STEP;
        return "substeps";
    }
    if (lava_params_index(b->params, b->param_count, "step_rate") >= 0) {
        *base = 40;
        *step_of_one = 1.0;
        return "step_rate";
    }
    return NULL;
}

static void run_conv(const bench_config *c, const char *name, conv_job *j)
{
    bench_scene s;
    char err[8192];
    if (bench_scene_open(&s, name, LAVA_QUALITY_DEFAULT, NULL, 0, BENCH_SEED, err,
                         sizeof err) != 0)
        return;
    double base, one;
    const char *knob = step_knob(&s.plugin.backend, &base, &one);
    /* Every run shares the warm-up, at the default step; only the last second differs. */
    bench_scene_run(&s, c->quick ? 5.0 : 60.0);
    if (!knob || bench_scene_set(&s, knob, j->knob_value) != 0) {
        bench_scene_close(&s);
        return;
    }
    bench_scene_run(&s, CONV_HORIZON);
    lava_demand d;
    bench_view_demand(&s, LAVA_WANT_DIAGNOSTICS, &d);
    lava_frame f;
    memset(&f, 0, sizeof f);
    f.struct_size = sizeof f;
    s.plugin.backend.fill_frame(s.sim, &d, &f);
    j->points = f.point_count < CONV_MAX_POINTS ? f.point_count : CONV_MAX_POINTS;
    for (uint32_t i = 0; i < j->points; i++)
        memcpy(&j->pos[3 * i], f.points[i].position, sizeof f.points[i].position);
    j->ok = 1;
    bench_scene_close(&s);
}

/* RMS distance from each point of a to the nearest point of b. Nearest, not same index: a
   backend may reorder its arrays (the particles backend sorts them by cell), and while the
   error is well under the spacing the nearest point is the same particle. */
static double nearest_rms(const conv_job *a, const conv_job *b)
{
    if (!a->points || !b->points)
        return NAN;
    double sum = 0;
    for (uint32_t i = 0; i < a->points; i++) {
        const float *p = &a->pos[3 * i];
        double best = INFINITY;
        for (uint32_t k = 0; k < b->points; k++) {
            const float *q = &b->pos[3 * k];
            double dx = (double)p[0] - q[0], dy = (double)p[1] - q[1], dz = (double)p[2] - q[2];
            double d = dx * dx + dy * dy + dz * dz;
            if (d < best)
                best = d;
        }
        sum += best;
    }
    return sqrt(sum / a->points);
}

/* ---- The worker pool ------------------------------------------------------------------------ */

typedef struct task {
    int kind;            /* 0 long run, 1 convergence */
    int index;
    double weight;       /* expected cost, to start the longest first */
    char label[96];
} task;

static int by_weight(const void *a, const void *b)
{
    double x = ((const task *)a)->weight, y = ((const task *)b)->weight;
    return x < y ? 1 : x > y ? -1 : 0;
}

static void *shared(size_t bytes)
{
    void *p = mmap(NULL, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
    return p == MAP_FAILED ? NULL : p;
}

static void fill_accuracy(bench_accuracy *a, const longrun_job *j, const longrun_job *ultra)
{
    memset(a, 0, sizeof *a);
    if (!j->ok || !j->samples)
        return;
    a->done = 1;
    a->samples = j->samples;
    a->mean_height = hist_mean(&j->height);
    a->mean_blobs = j->blob_sum / j->samples;
    a->mean_rise = hist_mean(&j->rise);
    a->mean_fall = hist_mean(&j->fall);
    a->volume_ratio = j->volume_samples ? j->volume_sum / j->volume_samples : NAN;
    a->outside_glass = j->outside;
    a->non_finite = j->non_finite;
    if (!ultra || !ultra->ok)
        return;
    a->w1_height = hist_w1(&j->height, &ultra->height);
    a->w1_rise = hist_w1(&j->rise, &ultra->rise);
    a->w1_fall = hist_w1(&j->fall, &ultra->fall);
    double uh = hist_mean(&ultra->height), ur = hist_mean(&ultra->rise);
    double uf = hist_mean(&ultra->fall), ub = ultra->blob_sum / ultra->samples;
    a->err_height = a->w1_height / uh;
    a->err_blobs = fabs(a->mean_blobs - ub) / ub;
    a->err_rise = a->w1_rise / ur;
    a->err_fall = a->w1_fall / uf;
    a->err_longrun = fmax(fmax(a->err_height, a->err_blobs), fmax(a->err_rise, a->err_fall));
}

void bench_accuracy_run(const bench_config *c, char names[][64], int backends,
                        const double physics_ms[][LAVA_QUALITY_COUNT],
                        bench_accuracy acc[][LAVA_QUALITY_COUNT], bench_accuracy *noise,
                        bench_convergence *conv)
{
    int n_long = backends * (LAVA_QUALITY_COUNT + 1), per_conv = c->halvings + 1;
    int n_conv = backends * per_conv;
    longrun_job *lj = shared((size_t)n_long * sizeof *lj);
    conv_job *cj = shared((size_t)n_conv * sizeof *cj);
    task *tasks = calloc((size_t)(n_long + n_conv), sizeof *tasks);
    if (!lj || !cj || !tasks) {
        bench_progress("accuracy: out of memory");
        free(tasks);
        return;
    }
    int nt = 0;
    for (int b = 0; b < backends; b++)
        for (int q = 0; q <= LAVA_QUALITY_COUNT; q++) {
            longrun_job *j = &lj[b * (LAVA_QUALITY_COUNT + 1) + q];
            /* The extra run is the default level with another seed: the noise floor. */
            j->backend = b;
            j->level = q < LAVA_QUALITY_COUNT ? q : LAVA_QUALITY_DEFAULT;
            j->seed = q < LAVA_QUALITY_COUNT ? BENCH_SEED : BENCH_SEED + 1;
            tasks[nt] = (task){0, b * (LAVA_QUALITY_COUNT + 1) + q,
                               physics_ms[b][j->level] * c->long_run, ""};
            snprintf(tasks[nt].label, sizeof tasks[nt].label, "%s %s%s, %.0f simulated s",
                     names[b], lava_cli_quality_name((lava_quality)j->level),
                     q < LAVA_QUALITY_COUNT ? "" : " (seed 2)", c->long_run);
            nt++;
        }
    for (int b = 0; b < backends; b++) {
        bench_scene s;
        char err[8192];
        double base = 0, one = 0;
        const char *knob = NULL;
        if (bench_scene_open(&s, names[b], LAVA_QUALITY_DEFAULT, NULL, 0, BENCH_SEED, err,
                             sizeof err) == 0) {
            knob = step_knob(&s.plugin.backend, &base, &one);
            bench_scene_close(&s);
        }
        snprintf(conv[b].knob, sizeof conv[b].knob, "%s", knob ? knob : "");
        if (!knob)
            continue;
        for (int k = 0; k < per_conv; k++) {
            conv_job *j = &cj[b * per_conv + k];
            j->backend = b;
            j->index = k;
            /* The reference is four times finer than the finest tested step. */
            j->knob_value = base * pow(2.0, k < c->halvings ? k : c->halvings + 1);
            j->step = strcmp(knob, "substeps") == 0 ? one / j->knob_value : 1.0 / j->knob_value;
            /* Its cost grows with the step count, from the default level's. */
            double steps = strcmp(knob, "substeps") == 0 ? j->knob_value
                                                         : j->knob_value * LAVA_PHYSICS_STEP;
            tasks[nt] = (task){1, b * per_conv + k,
                               physics_ms[b][LAVA_QUALITY_DEFAULT] *
                                   ((c->quick ? 5.0 : 60.0) + CONV_HORIZON * steps), ""};
            snprintf(tasks[nt].label, sizeof tasks[nt].label, "%s %s=%g for %.0f s", names[b],
                     knob, j->knob_value, CONV_HORIZON);
            nt++;
        }
    }
    qsort(tasks, (size_t)nt, sizeof *tasks, by_weight);

    int running = 0, next = 0, finished = 0;
    while (finished < nt) {
        while (running < c->jobs && next < nt) {
            fflush(NULL);
            pid_t pid = fork();
            if (pid == 0) {
                task *t = &tasks[next];
                if (t->kind == 0)
                    run_longrun(c, names[lj[t->index].backend], &lj[t->index]);
                else
                    run_conv(c, names[cj[t->index].backend], &cj[t->index]);
                _exit(0);
            }
            if (pid < 0)
                break;
            bench_progress("accuracy %d/%d: %s", next + 1, nt, tasks[next].label);
            next++;
            running++;
        }
        int status;
        if (wait(&status) < 0)
            break;
        running--;
        finished++;
    }

    for (int b = 0; b < backends; b++) {
        const longrun_job *base = &lj[b * (LAVA_QUALITY_COUNT + 1)];
        const longrun_job *ultra = &base[LAVA_QUALITY_ULTRA];
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
            fill_accuracy(&acc[b][q], &base[q], ultra);
        /* Noise floor: the default level against itself with another seed. */
        fill_accuracy(&noise[b], &base[LAVA_QUALITY_COUNT], &base[LAVA_QUALITY_DEFAULT]);

        bench_convergence *cv = &conv[b];
        cv->count = 0;
        const conv_job *ref = &cj[b * per_conv + c->halvings];
        if (!conv[b].knob[0] || !ref->ok)
            continue;
        cv->finest = ref->step;
        for (int k = 0; k < c->halvings && k < 8; k++) {
            const conv_job *j = &cj[b * per_conv + k];
            cv->step[k] = j->step;
            cv->rms[k] = j->ok ? (nearest_rms(j, ref) + nearest_rms(ref, j)) / 2 : NAN;
            cv->count = k + 1;
        }
        for (int k = 0; k < cv->count; k++)
            cv->order[k] = k + 1 < cv->count && cv->rms[k] > 0 && cv->rms[k + 1] > 0
                               ? log2(cv->rms[k] / cv->rms[k + 1]) : NAN;
    }
    munmap(lj, (size_t)n_long * sizeof *lj);
    munmap(cj, (size_t)n_conv * sizeof *cj);
    free(tasks);
}
