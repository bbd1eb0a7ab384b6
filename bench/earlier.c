/* The output folder's memory: what earlier runs left there, read back so the sections not rerun
   keep their figures and the plan has costs; the sections by name, and runs.csv written. */
#include "bench_private.h"

#include <errno.h>
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

const char *const bench_section_names[BENCH_SECTION_COUNT] = {
    "backends", "long", "convergence", "surface", "scaling", "mesh", "demand", "plot",
    "reference"};

int bench_parse_sections(const char *list, unsigned *out)
{
    char buf[512];
    snprintf(buf, sizeof buf, "%s", list);
    unsigned m = 0;
    for (char *save = NULL, *tok = strtok_r(buf, ",", &save); tok;
         tok = strtok_r(NULL, ",", &save)) {
        int found = strcmp(tok, "costs") == 0 ? 0 : -1;
        for (int i = 0; i < BENCH_SECTION_COUNT; i++)
            if (strcmp(tok, bench_section_names[i]) == 0)
                found = i;
        if (strcmp(tok, "all") == 0)
            m |= BENCH_ALL;
        else if (found < 0)
            return -1;
        else
            m |= 1u << found;
    }
    *out = m;
    return m ? 0 : -1;
}

/* The fields of one CSV line, split at commas in place; their count. */
static int split_csv(char *line, char **f, int max)
{
    int n = 0;
    line[strcspn(line, "\r\n")] = '\0';
    for (char *p = line; n < max;) {
        f[n++] = p;
        char *comma = strchr(p, ',');
        if (!comma)
            break;
        *comma = '\0';
        p = comma + 1;
    }
    return n;
}

static int column(char **head, int n, const char *name)
{
    for (int i = 0; i < n; i++)
        if (strcmp(head[i], name) == 0)
            return i;
    return -1;
}

/* A number from a row by column name; NAN when the column or the value is missing. */
static double field(char **head, int nh, char **f, int n, const char *name)
{
    int i = column(head, nh, name);
    return i >= 0 && i < n && f[i][0] ? atof(f[i]) : NAN;
}

static FILE *open_earlier(const bench_config *c, const char *file, char *head, size_t size,
                          char **cols, int *ncols)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", c->out_dir, file);
    FILE *f = fopen(path, "r");
    if (f && !fgets(head, (int)size, f)) {
        fclose(f);
        f = NULL;
    }
    if (f)
        *ncols = split_csv(head, cols, 64);
    return f;
}

int bench_backend_index(char names[][64], int n, const char *name)
{
    for (int b = 0; b < n; b++)
        if (strcmp(names[b], name) == 0)
            return b;
    return -1;
}

/* quality.csv's columns read back into a level's cost and accuracy (the numbers that are
   doubles; the invariants' counts are read apart). */
typedef struct quality_column {
    const char *name;
    size_t offset;
} quality_column;

#define COST_COLUMN(column, member) {column, offsetof(bench_level_cost, member)}
static const quality_column cost_columns[] = {
    COST_COLUMN("physics_ms_per_sim_s", physics_ms_per_sim_s),
    COST_COLUMN("surface_ms_per_frame", surface_ms_per_frame),
    COST_COLUMN("triangles_per_frame", triangles_per_frame),
    COST_COLUMN("frame_cpu_ms", frame_cpu_ms),
    COST_COLUMN("frame_noise_ms", frame_noise_ms),
    COST_COLUMN("peak_rss_mb", peak_rss_mb),
};
#undef COST_COLUMN

#define ACCURACY_COLUMN(column, member) {column, offsetof(bench_accuracy, member)}
static const quality_column accuracy_columns[] = {
    ACCURACY_COLUMN("mean_height_cm", mean_height), ACCURACY_COLUMN("w1_height_cm", w1_height),
    ACCURACY_COLUMN("err_height", err_height),      ACCURACY_COLUMN("mean_blobs", mean_blobs),
    ACCURACY_COLUMN("err_blobs", err_blobs),        ACCURACY_COLUMN("mean_rise_cm_s", mean_rise),
    ACCURACY_COLUMN("w1_rise_cm_s", w1_rise),       ACCURACY_COLUMN("err_rise", err_rise),
    ACCURACY_COLUMN("mean_fall_cm_s", mean_fall),   ACCURACY_COLUMN("w1_fall_cm_s", w1_fall),
    ACCURACY_COLUMN("err_fall", err_fall),          ACCURACY_COLUMN("err_longrun", err_longrun),
    ACCURACY_COLUMN("volume_ratio", volume_ratio),  ACCURACY_COLUMN("long_cpu_s", cpu_s),
    ACCURACY_COLUMN("long_run_s", long_run),        ACCURACY_COLUMN("samples", samples),
    /* Newer columns: a file from before them reads as not measured (NAN). */
    ACCURACY_COLUMN("volume_worst", volume_worst),  ACCURACY_COLUMN("smoothness", smoothness),
    ACCURACY_COLUMN("aspect_rise", aspect_rise),    ACCURACY_COLUMN("aspect_fall", aspect_fall),
    ACCURACY_COLUMN("contact_max_cm", contact_max),
    ACCURACY_COLUMN("contact_median_cm", contact_median),
    ACCURACY_COLUMN("pool_cover", pool_cover),
    ACCURACY_COLUMN("err_lo", err_lo),              ACCURACY_COLUMN("err_hi", err_hi),
    ACCURACY_COLUMN("runs", runs),
    ACCURACY_COLUMN("pool_lifted", pool_lifted),    ACCURACY_COLUMN("bulb_bare", bulb_bare),
};
#undef ACCURACY_COLUMN

static void load_quality(const bench_config *c, char names[][64], int n,
                         bench_level_cost cost[][LAVA_QUALITY_COUNT],
                         bench_accuracy acc[][LAVA_QUALITY_COUNT], bench_accuracy *noise)
{
    char head[4096], line[4096], *h[64], *f[64];
    int nh = 0;
    FILE *in = open_earlier(c, "quality.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        int b = nf > 2 ? bench_backend_index(names, n, f[0]) : -1, q = -1;
        for (int k = 0; b >= 0 && k < LAVA_QUALITY_COUNT; k++)
            if (strcmp(f[1], lava_cli_quality_name((lava_quality)k)) == 0)
                q = k;
        /* The noise floor's row is LEVEL-seedN, LEVEL the backend's default: an earlier
           default's row says nothing of this one. */
        const char *seed = b >= 0 ? strstr(f[1], "-seed") : NULL;
        const char *def = b >= 0 ? lava_cli_quality_name(bench_default_level(names[b])) : "";
        int is_noise = seed && (size_t)(seed - f[1]) == strlen(def) &&
                       strncmp(f[1], def, strlen(def)) == 0;
        if (q < 0 && !is_noise)
            continue;
#define F(name) field(h, nh, f, nf, name)
        if (q >= 0 && isfinite(F("physics_ms_per_sim_s"))) {
            bench_level_cost *r = &cost[b][q];
            r->done = 1;
            for (size_t i = 0; i < sizeof cost_columns / sizeof cost_columns[0]; i++)
                *(double *)((char *)r + cost_columns[i].offset) = F(cost_columns[i].name);
        }
        bench_accuracy *a = is_noise ? &noise[b] : &acc[b][q];
        if (isfinite(F("mean_height_cm"))) {
            a->done = 1;
            for (size_t i = 0; i < sizeof accuracy_columns / sizeof accuracy_columns[0]; i++)
                *(double *)((char *)a + accuracy_columns[i].offset) = F(accuracy_columns[i].name);
            a->outside_glass = (uint64_t)fmax(0, F("outside_glass"));
            a->non_finite = (uint64_t)fmax(0, F("non_finite"));
        }
#undef F
    }
    if (in)
        fclose(in);
}

static void load_convergence(const bench_config *c, char names[][64], int n,
                             bench_convergence *conv)
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0;
    FILE *in = open_earlier(c, "convergence.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        int b = nf > 5 ? bench_backend_index(names, n, f[0]) : -1;
        if (b < 0 || conv[b].count >= 8)
            continue;
        bench_convergence *cv = &conv[b];
        snprintf(cv->knob, sizeof cv->knob, "%s", f[1]);
        cv->step[cv->count] = field(h, nh, f, nf, "step_s");
        cv->rms[cv->count] = field(h, nh, f, nf, "rms_cm");
        cv->order[cv->count] = field(h, nh, f, nf, "order");
        cv->finest = field(h, nh, f, nf, "reference_step_s");
        cv->count++;
    }
    if (in)
        fclose(in);
}

static void load_series(const bench_config *c, char names[][64], int n,
                        bench_series_point series[][BENCH_SERIES_MAX])
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0, count[BENCH_MAX_BACKENDS] = {0};
    FILE *in = open_earlier(c, "knobs.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        int b = nf > 4 ? bench_backend_index(names, n, f[0]) : -1;
        if (b < 0 || count[b] >= BENCH_SERIES_MAX)
            continue;
        bench_series_point *pt = &series[b][count[b]++];
#define F(name) field(h, nh, f, nf, name)
        snprintf(pt->knob, sizeof pt->knob, "%s", f[1]);
        pt->value = F("value");
        pt->base = F("default_value");
        bench_accuracy *a = &pt->acc;
        a->err_longrun = F("err_longrun");
        a->err_lo = F("err_lo");
        a->err_hi = F("err_hi");
        a->err_height = F("err_height");
        a->err_blobs = F("err_blobs");
        a->err_rise = F("err_rise");
        a->err_fall = F("err_fall");
        a->cpu_s = F("long_cpu_s");
        a->long_run = F("long_run_s");
        a->runs = 1;
        a->done = isfinite(a->err_longrun);
#undef F
    }
    if (in)
        fclose(in);
}

static int load_balls(const bench_config *c, bench_ball_error *ball, int max)
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0, n = 0;
    FILE *in = open_earlier(c, "surface_ball.csv", head, sizeof head, h, &nh);
    while (in && n < max && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        if (nf < 4)
            continue;
        ball[n++] = (bench_ball_error){field(h, nh, f, nf, "cell_cm"),
                                       field(h, nh, f, nf, "volume_error"),
                                       field(h, nh, f, nf, "hausdorff_cm"),
                                       (uint32_t)fmax(0, field(h, nh, f, nf, "triangles"))};
    }
    if (in)
        fclose(in);
    return n;
}

static void load_runs(const bench_config *c, bench_section_run *runs)
{
    char head[1024], line[1024], *h[64], *f[64];
    int nh = 0;
    FILE *in = open_earlier(c, "runs.csv", head, sizeof head, h, &nh);
    while (in && fgets(line, sizeof line, in)) {
        int nf = split_csv(line, f, 64);
        for (int i = 0; i < BENCH_SECTION_COUNT && nf >= 6; i++)
            if (strcmp(f[0], bench_section_names[i]) == 0) {
                snprintf(runs[i].run, sizeof runs[i].run, "%s", f[1]);
                snprintf(runs[i].date, sizeof runs[i].date, "%s", f[2]);
                snprintf(runs[i].backends, sizeof runs[i].backends, "%s", f[5]);
                runs[i].wall_s = atof(f[3]);
                runs[i].long_run_s = atof(f[4]);
            }
    }
    if (in)
        fclose(in);
}

void bench_save_runs(const bench_config *c, const bench_section_run *runs)
{
    FILE *o = bench_open_csv(c, "runs.csv");
    if (!o)
        return;
    fprintf(o, "section,run,date,wall_s,long_run_s,backends\n");
    for (int i = 0; i < BENCH_SECTION_COUNT; i++)
        if (runs[i].run[0])
            fprintf(o, "%s,%s,%s,%.1f,%.0f,%s\n", bench_section_names[i], runs[i].run, runs[i].date,
                    runs[i].wall_s, runs[i].long_run_s, runs[i].backends);
    fclose(o);
}

FILE *bench_open_csv(const bench_config *c, const char *file)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/%s", c->out_dir, file);
    FILE *f = fopen(path, "w");
    if (!f)
        bench_progress("%s: %s", path, strerror(errno));
    return f;
}

int bench_section_runs(const bench_config *c, const bench_figures *fig, int i)
{
    return (c->sections & (1u << i)) && !((i == 4 || i == 8) && !fig->any_particles) &&
           !(i == 5 && !fig->any_mesh);
}

void bench_load_earlier(const bench_config *c, bench_figures *fig)
{
    load_quality(c, fig->names, fig->n, fig->cost, fig->acc, fig->noise);
    load_convergence(c, fig->names, fig->n, fig->conv);
    load_series(c, fig->names, fig->n, fig->series);
    fig->balls = load_balls(c, fig->ball, BENCH_MAX_BALLS);
    load_runs(c, fig->runs);
    fig->earlier = fig->cost[0][0].done || fig->acc[0][0].done;
}

void bench_note_runs(const bench_config *c, bench_figures *fig, const char *only_backends,
                     const double *walls)
{
    time_t now = time(NULL);
    char today[16];
    strftime(today, sizeof today, "%Y-%m-%d", gmtime(&now));
    for (int i = 0; i < BENCH_SECTION_COUNT; i++) {
        if (!bench_section_runs(c, fig, i))
            continue;
        bench_section_run *r = &fig->runs[i];
        snprintf(r->run, sizeof r->run, "%s", c->quick ? "quick" : "full");
        snprintf(r->date, sizeof r->date, "%s", today);
        snprintf(r->backends, sizeof r->backends, "%s",
                 only_backends && i != 7 && i != 6 && i != 3 ? only_backends : "all");
        for (char *s = strchr(r->backends, ','); s; s = strchr(s, ','))
            *s = ' ';   /* one CSV field */
        r->wall_s = walls[i];
        r->long_run_s = c->long_run;
    }
}
