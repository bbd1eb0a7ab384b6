/* lavabench's output: the printed tables and their CSV files, and the markdown of
   summary.md and of the doc's generated section (with the plot), from all the figures. */
#include "bench_private.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "surface.h"

#define DOC_BEGIN "<!-- lavabench: generated from here -->"
#define DOC_END "<!-- lavabench: generated up to here -->"
#define LONGRUN_GOAL 0.10             /* the default within 10% of ultra's statistics ... */
#define COST_GOAL 20.0                /* ... at no more than a twentieth of its cost */

/* What a level's error is judged on: the upper end of its interval (its point value where a
   quality.csv from before the intervals has none). */
static double judged_error(const bench_accuracy *a)
{
    return isfinite(a->err_hi) ? a->err_hi : a->err_longrun;
}

/* The cheapest level within LONGRUN_GOAL of ultra's long-run statistics at the upper end of
   its interval, or -1. */
static int best_level(const bench_level_cost *cost, const bench_accuracy *acc)
{
    int best = -1;
    for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
        if (cost[q].done && acc[q].done && (q == LAVA_QUALITY_ULTRA ||
                                            judged_error(&acc[q]) <= LONGRUN_GOAL) &&
            (best < 0 || bench_level_cost_ms(&cost[q]) < bench_level_cost_ms(&cost[best])))
            best = q;
    return best;
}

/* ", the cost" as "1/N of ultra's", or "n/a". */
static double ultra_ratio(const bench_level_cost *cost, int q)
{
    return bench_level_cost_ms(&cost[LAVA_QUALITY_ULTRA]) / bench_level_cost_ms(&cost[q]);
}

/* The goal for the note, per backend: one line of prose about the default and the pick. */
static void goal_verdict(char *out, size_t size, const bench_level_cost *cost,
                         const bench_accuracy *acc, int def)
{
    const bench_accuracy *d = &acc[def];
    double ratio = ultra_ratio(cost, def);
    if (!d->done || !isfinite(ratio)) {
        snprintf(out, size, "not measured");
        return;
    }
    int near = judged_error(d) <= LONGRUN_GOAL, cheap = ratio >= COST_GOAL;
    snprintf(out, size, "%s%s%s%s", near && cheap ? "**met**" : "**not met**",
             near ? "" : ": error over 10%", !near && !cheap ? " and" : !cheap ? ":" : "",
             cheap ? "" : " cost over 1/20");
}

/* Which run the figures come from, and the sections rerun apart from it. */
static void provenance(FILE *md, const bench_section_run *runs, unsigned sections_with_figures,
                       const char names[][64], int n,
                       const bench_accuracy acc[][LAVA_QUALITY_COUNT])
{
    const bench_section_run *base = &runs[0];
    /* The long runs' length, per backend when an --only rerun left them unequal. */
    char lengths[BENCH_MAX_BACKENDS * 80] = "";
    double first = acc[0][LAVA_QUALITY_ULTRA].long_run;
    int mixed = 0;
    for (int b = 1; b < n; b++)
        mixed |= acc[b][LAVA_QUALITY_ULTRA].long_run != first;
    if (!mixed)
        snprintf(lengths, sizeof lengths, "%.0f simulated s", first);
    for (int b = 0; mixed && b < n; b++) {
        size_t used = strlen(lengths);
        snprintf(lengths + used, sizeof lengths - used, "%s%.40s %.0f s", b ? ", " : "",
                 names[b], acc[b][LAVA_QUALITY_ULTRA].long_run);
    }
    int quick = strcmp(runs[1].run, "quick") == 0 && runs[1].long_run_s == 30.0;
    fprintf(md, "Figures from a %s run (`%s`) on %s, seed %d, default theme; long runs of %s "
                "(the first %s not counted). Timings are CPU time: compare ratios within "
                "one run.",
            base->run[0] ? base->run : "?",
            strcmp(base->run, "quick") == 0 ? "make bench BENCH=quick" : "make bench",
            base->date[0] ? base->date : "?", BENCH_SEED, lengths, quick ? "10 s" : "15%");
    int differs = 0;
    for (int i = 0; i < BENCH_SECTION_COUNT; i++)
        if ((sections_with_figures & (1u << i)) && runs[i].run[0] &&
            (strcmp(runs[i].run, base->run) || strcmp(runs[i].date, base->date) ||
             strcmp(runs[i].backends, "all")))
            differs = 1;
    if (differs) {
        fprintf(md, " Sections rerun apart (`--only`; run, date, backends):");
        const char *sep = " ";
        for (int i = 0; i < BENCH_SECTION_COUNT; i++)
            if ((sections_with_figures & (1u << i)) && runs[i].run[0]) {
                fprintf(md, "%s%s %s %s (%s)", sep, bench_section_names[i], runs[i].run,
                        runs[i].date, runs[i].backends);
                sep = "; ";
            }
        fprintf(md, ".");
    }
    fprintf(md, "\n\n");
}

/* One figure for a table, scaled and in fmt, or "n/a" when it was not measured. */
static const char *figure(char *buf, size_t size, const char *fmt, double v, double scale)
{
    if (isfinite(v))
        snprintf(buf, size, fmt, scale * v);
    else
        snprintf(buf, size, "n/a");
    return buf;
}

/* An error's interval as "4.1 to 9.8%", or "n/a". */
static const char *interval(char *buf, size_t size, const bench_accuracy *a)
{
    if (isfinite(a->err_lo) && isfinite(a->err_hi))
        snprintf(buf, size, "%.1f to %.1f%%", 100 * a->err_lo, 100 * a->err_hi);
    else
        snprintf(buf, size, "n/a");
    return buf;
}

/* The drawn wax's looks as the tables print them: the worst blob volume and the smoothness
   in %, the aspects rising and falling, the contact's max and median in cm. */
typedef struct looks_text {
    char volume[16], smooth[16], rise[16], fall[16], contact_max[16], contact_median[16];
    char pool[16], lifted[16], bare[16];
} looks_text;

static void looks(const bench_accuracy *a, looks_text *t)
{
    figure(t->volume, sizeof t->volume, "%.1f%%", a->volume_worst, 100);
    figure(t->smooth, sizeof t->smooth, "%.2f%%", a->smoothness, 100);
    figure(t->rise, sizeof t->rise, "%.2f", a->aspect_rise, 1);
    figure(t->fall, sizeof t->fall, "%.2f", a->aspect_fall, 1);
    figure(t->contact_max, sizeof t->contact_max, "%.2f", a->contact_max, 1);
    figure(t->contact_median, sizeof t->contact_median, "%.2f", a->contact_median, 1);
    figure(t->pool, sizeof t->pool, "%.0f%%", a->pool_cover, 100);
    figure(t->lifted, sizeof t->lifted, "%.1f%%", a->pool_lifted, 100);
    figure(t->bare, sizeof t->bare, "%.1f%%", a->bulb_bare, 100);
}

/* The knob series: what each resolution knob buys at the default level. */
static void write_series_markdown(FILE *md, const char names[][64], int n,
                                  const bench_accuracy acc[][LAVA_QUALITY_COUNT],
                                  const bench_series_point series[][BENCH_SERIES_MAX])
{
    fprintf(md, "What each resolution knob buys: the default level's long-run error against "
                "ultra with one knob changed (one run, seed %d; the default's own row is its "
                "pooled runs), and its 90%% interval (`knobs.csv`):\n\n"
                "| backend | knob | value | x default | long-run error | 90%% interval | height | "
                "blobs | rise | fall |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n",
            BENCH_SEED);
    for (int b = 0; b < n; b++) {
        const bench_accuracy *d = &acc[b][(int)bench_default_level(names[b])];
        for (int i = 0; i < BENCH_SERIES_MAX; i++) {
            const bench_series_point *pt = &series[b][i];
            if (!pt->knob[0])
                continue;
            /* The default's own row first, once per knob. */
            int first = 1;
            for (int k = 0; k < i; k++)
                first &= strcmp(series[b][k].knob, pt->knob) != 0;
            char iv[48];
            if (first && d->done)
                fprintf(md, "| %s | %s | %g | 1 (default) | %.1f%% | %s | %.1f%% | %.1f%% | "
                            "%.1f%% | %.1f%% |\n", names[b], pt->knob, pt->base,
                        100 * d->err_longrun, interval(iv, sizeof iv, d), 100 * d->err_height,
                        100 * d->err_blobs, 100 * d->err_rise, 100 * d->err_fall);
            const bench_accuracy *a = &pt->acc;
            if (!a->done) {
                fprintf(md, "| %s | %s | %g | %g | n/a | n/a | | | | |\n", names[b], pt->knob,
                        pt->value, pt->value / pt->base);
                continue;
            }
            fprintf(md, "| %s | %s | %g | %g | %.1f%% | %s | %.1f%% | %.1f%% | %.1f%% | "
                        "%.1f%% |\n", names[b], pt->knob, pt->value, pt->value / pt->base,
                    100 * a->err_longrun, interval(iv, sizeof iv, a), 100 * a->err_height,
                    100 * a->err_blobs, 100 * a->err_rise, 100 * a->err_fall);
        }
    }
    fprintf(md, "\n![error against each knob](../bench/results/knobs.png)\n\n");
}

/* The generated markdown: the quality table, the pick, convergence and surface error. */
static void write_markdown(FILE *md, const char names[][64], int n,
                           const bench_level_cost cost[][LAVA_QUALITY_COUNT],
                           const bench_accuracy acc[][LAVA_QUALITY_COUNT],
                           const bench_accuracy *noise,
                           const bench_series_point series[][BENCH_SERIES_MAX],
                           const bench_convergence *conv, const bench_ball_error *ball,
                           int balls, const bench_section_run *runs)
{
    provenance(md, runs, BENCH_COSTS | BENCH_LONG | BENCH_CONV | BENCH_SURFACE, names, n, acc);
    fprintf(md, "| backend | level | physics ms/sim s | surface ms/frame | cost ms/sim s | "
                "x ultra | frame CPU ms | peak MB | height W1 | blobs | rise W1 | fall W1 | "
                "long-run error | 90%% interval | runs | wax volume | outside, non-finite | "
                "worst blob volume | smoothness | aspect rising, falling | contact max, median cm "
                "| pool over half | pool lifted whole, bulb bare |\n");
    fprintf(md, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
                "---:|---:|---:|---:|---:|---:|---:|\n");
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            const bench_level_cost *r = &cost[b][q];
            const bench_accuracy *a = &acc[b][q];
            char volume[32] = "n/a";
            if (isfinite(a->volume_ratio))
                snprintf(volume, sizeof volume, "%.3f", a->volume_ratio);
            looks_text t;
            looks(a, &t);
            char iv[48];
            fprintf(md, "| %s | %s%s | %.1f | %.2f | %.1f | 1/%.1f | %.1f | %.0f | %.1f%% | "
                        "%.1f (%.1f%%) | %.1f%% | %.1f%% | **%.1f%%** | %s | %.0f | %s | %llu, "
                        "%llu | %s | %s | %s, %s | %s, %s | %s | %s, %s |\n",
                    names[b], lava_cli_quality_name((lava_quality)q),
                    q == (int)bench_default_level(names[b]) ? " (default)" : "",
                    r->physics_ms_per_sim_s,
                    r->surface_ms_per_frame, bench_level_cost_ms(r), ultra_ratio(cost[b], q),
                    r->frame_cpu_ms, r->peak_rss_mb, 100 * a->err_height, a->mean_blobs,
                    100 * a->err_blobs, 100 * a->err_rise, 100 * a->err_fall,
                    100 * a->err_longrun, interval(iv, sizeof iv, a), a->runs, volume,
                    (unsigned long long)a->outside_glass, (unsigned long long)a->non_finite,
                    t.volume, t.smooth, t.rise, t.fall, t.contact_max, t.contact_median, t.pool,
                    t.lifted, t.bare);
        }
    fprintf(md, "\n*runs*: the seeds pooled (%d upwards): every level below ultra at %d seeds, "
                "ultra at %d. The *90%% interval* is a block bootstrap of the level's runs and "
                "ultra's (`bench_error_interval`, `bench/stats.c`); a level is judged on its "
                "upper end. Noise floor (one run of the default level, seed %d, against another, "
                "seed %d, same measures, with its interval):", BENCH_SEED, BENCH_DEFAULT_SEEDS,
            BENCH_ULTRA_SEEDS, BENCH_SEED + 1, BENCH_SEED);
    for (int b = 0; b < n; b++) {
        char iv[48];
        fprintf(md, " %s %.1f%% (%s)%s", names[b], 100 * noise[b].err_longrun,
                interval(iv, sizeof iv, &noise[b]), b + 1 < n ? ";" : ".");
    }
    fprintf(md, "\n\nEach backend's default level against the goal (within %.0f%% of ultra's "
                "long-run statistics, at the upper end of its 90%% interval, at no more than "
                "1/%.0f of its cost), and its best trade (the cheapest level within %.0f%% of "
                "ultra, judged the same way):\n\n"
                "| backend | default | its error | 90%% interval | noise floor | its cost | goal | "
                "best trade | its error, interval | its cost |\n"
                "|---|---|---:|---:|---:|---:|---|---|---:|---:|\n",
            100 * LONGRUN_GOAL, COST_GOAL, 100 * LONGRUN_GOAL);
    for (int b = 0; b < n; b++) {
        int best = best_level(cost[b], acc[b]), def = (int)bench_default_level(names[b]);
        char verdict[96];
        goal_verdict(verdict, sizeof verdict, cost[b], acc[b], def);
        char iv[48];
        fprintf(md, "| %s | %s | %.1f%% | %s | %.1f%% | 1/%.1f of ultra's | %s | %s | ", names[b],
                lava_cli_quality_name((lava_quality)def), 100 * acc[b][def].err_longrun,
                interval(iv, sizeof iv, &acc[b][def]), 100 * noise[b].err_longrun,
                ultra_ratio(cost[b], def), verdict,
                best >= 0 ? lava_cli_quality_name((lava_quality)best) : "none");
        if (best >= 0)
            fprintf(md, "%.1f%% (%s) | 1/%.1f |\n", 100 * acc[b][best].err_longrun,
                    interval(iv, sizeof iv, &acc[b][best]), ultra_ratio(cost[b], best));
        else
            fprintf(md, " | |\n");
    }
    fprintf(md, "\n![error against cost](../bench/results/pareto.png)\n\n");
    write_series_markdown(md, names, n, acc, series);
    fprintf(md, "Trajectory error after 1 s from one warmed-up state, against a step four "
                "times finer than the finest shown (RMS of the distance to the nearest point "
                "of the other run, both ways), "
                "and the observed order:\n\n| backend | knob | step s | RMS cm | order |\n"
                "|---|---|---:|---:|---:|\n");
    for (int b = 0; b < n; b++)
        for (int k = 0; k < conv[b].count; k++)
            fprintf(md, "| %s | %s | %.3g | %.3g | %.2f |\n", names[b], conv[b].knob,
                    conv[b].step[k], conv[b].rms[k], conv[b].order[k]);
    fprintf(md, "\nOne analytic ball (support 2 cm, iso radius %.3f cm) against grid cell:\n\n"
                "| cell cm | volume error | Hausdorff cm | Hausdorff / cell | triangles |\n"
                "|---:|---:|---:|---:|---:|\n",
            lava_surface_iso_radius(2.0, LAVA_SURFACE_DEFAULT_THRESHOLD, 1.0));
    for (int i = 0; i < balls; i++)
        fprintf(md, "| %.3g | %+.3f%% | %.4f | %.3f | %u |\n", ball[i].cell,
                100 * ball[i].volume_error, ball[i].hausdorff, ball[i].hausdorff / ball[i].cell,
                ball[i].triangles);
}

/* Replaces the generated section of the doc (between the markers) with the markdown. */
static int update_doc(const char *doc, const char *generated)
{
    FILE *f = fopen(doc, "r");
    if (!f) {
        bench_progress("%s: %s", doc, strerror(errno));
        return -1;
    }
    static char text[1 << 20];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = '\0';
    char *begin = strstr(text, DOC_BEGIN), *end = begin ? strstr(begin, DOC_END) : NULL;
    if (!begin || !end) {
        bench_progress("%s: no generated section (%s ... %s)", doc, DOC_BEGIN, DOC_END);
        return -1;
    }
    char tmp[4200];
    snprintf(tmp, sizeof tmp, "%s.tmp", doc);
    FILE *o = fopen(tmp, "w");
    if (!o)
        return -1;
    fwrite(text, 1, (size_t)(begin - text) + strlen(DOC_BEGIN), o);
    fprintf(o, "\n%s", generated);
    fputs(end, o);
    if (fclose(o) != 0 || rename(tmp, doc) != 0)
        return -1;
    return 0;
}

/* A number for a CSV, empty when it was not measured. */
static void num(FILE *f, int ok, const char *fmt, double v)
{
    fputc(',', f);
    if (ok && isfinite(v))
        fprintf(f, fmt, v);
}

static void write_quality_row(FILE *f, const char *backend, const char *level,
                              const bench_level_cost *r, const bench_accuracy *a)
{
    fprintf(f, "%s,%s", backend, level);
    int c = r && r->done, l = a->done;
    num(f, c, "%.3f", c ? r->physics_ms_per_sim_s : 0);
    num(f, c, "%.4f", c ? r->surface_ms_per_frame : 0);
    num(f, c, "%.3f", c ? bench_level_cost_ms(r) : 0);
    num(f, c, "%.3f", c ? r->frame_cpu_ms : 0);
    num(f, c, "%.3f", c ? r->frame_noise_ms : 0);
    num(f, c, "%.2f", c ? r->peak_rss_mb : 0);
    num(f, c, "%.0f", c ? r->triangles_per_frame : 0);
    const double v[] = {a->mean_height, a->w1_height, a->err_height, a->mean_blobs,
                        a->err_blobs, a->mean_rise, a->w1_rise, a->err_rise, a->mean_fall,
                        a->w1_fall, a->err_fall, a->err_longrun, a->volume_ratio,
                        (double)a->outside_glass, (double)a->non_finite, a->cpu_s,
                        a->long_run, a->samples, a->volume_worst, a->smoothness,
                        a->aspect_rise, a->aspect_fall, a->contact_max, a->contact_median,
                        a->pool_cover, a->err_lo, a->err_hi, a->runs, a->pool_lifted,
                        a->bulb_bare};
    const char *fmt[] = {"%.4f", "%.4f", "%.5f", "%.3f", "%.5f", "%.4f", "%.4f", "%.5f",
                         "%.4f", "%.4f", "%.5f", "%.5f", "%.4f", "%.0f", "%.0f", "%.1f",
                         "%.0f", "%.0f", "%.5f", "%.5f", "%.4f", "%.4f", "%.4f", "%.4f",
                         "%.4f", "%.5f", "%.5f", "%.0f", "%.4f", "%.4f"};
    _Static_assert(sizeof v / sizeof v[0] == sizeof fmt / sizeof fmt[0], "a format per column");
    for (size_t i = 0; i < sizeof v / sizeof v[0]; i++)
        num(f, l, fmt[i], v[i]);
    fputc('\n', f);
}

static void print_costs(const bench_config *c, const char names[][64], int n,
                        const bench_level_cost cost[][LAVA_QUALITY_COUNT])
{
    /* The table every earlier run printed: each backend at its default level. */
    FILE *csv = bench_open_csv(c, "backends.csv");
    if (!csv)
        return;
    fprintf(csv, "backend,level,physics_ms_per_sim_s,surface_ms_per_frame,triangles_per_frame,"
                 "frame_cpu_ms,frame_noise_ms,peak_rss_mb\n");
    printf("\nbackends at their default levels, seed %d, after %.0f simulated s (%s run)\n",
           BENCH_SEED, c->warmup, c->quick ? "quick" : "full");
    printf("  %-10s %-7s %16s %14s %12s %14s %16s %10s\n", "backend", "level",
           "physics ms/sim s", "surface ms/fr", "triangles", "surface tri/s", "frame CPU ms",
           "peak MB");
    int particles = -1;
    for (int b = 0; b < n; b++) {
        const char *level = lava_cli_quality_name(bench_default_level(names[b]));
        const bench_level_cost *r = &cost[b][bench_default_level(names[b])];
        if (strcmp(names[b], "particles") == 0)
            particles = b;
        /* Triangles the surface makes per second of its own CPU time. */
        double tri_rate = r->surface_ms_per_frame > 0.0
                              ? r->triangles_per_frame / (r->surface_ms_per_frame / 1000.0) : 0.0;
        printf("  %-10s %-7s %16.1f %14.2f %12.0f %14.3g %9.2f +-%5.2f %10.1f\n", names[b],
               level, r->physics_ms_per_sim_s, r->surface_ms_per_frame, r->triangles_per_frame,
               tri_rate, r->frame_cpu_ms, r->frame_noise_ms, r->peak_rss_mb);
        fprintf(csv, "%s,%s,%.3f,%.4f,%.0f,%.4f,%.4f,%.2f\n", names[b], level,
                r->physics_ms_per_sim_s,
                r->surface_ms_per_frame, r->triangles_per_frame, r->frame_cpu_ms,
                r->frame_noise_ms, r->peak_rss_mb);
    }
    fclose(csv);
    const bench_level_cost *pc =
        particles >= 0 ? &cost[particles][bench_default_level("particles")] : NULL;
    for (int b = 0; pc && pc->done && b < n; b++)
        if (b != particles) {
            const bench_level_cost *r = &cost[b][bench_default_level(names[b])];
            printf("  %s / particles: physics %.3f, whole frame %.3f\n", names[b],
                   r->physics_ms_per_sim_s / pc->physics_ms_per_sim_s,
                   r->frame_cpu_ms / pc->frame_cpu_ms);
        }
}

/* Every level: cost and error against ultra; quality.csv; the pick and the goal. */
static void print_quality(const bench_config *c, const char names[][64], int n,
                          const bench_level_cost cost[][LAVA_QUALITY_COUNT],
                          const bench_accuracy acc[][LAVA_QUALITY_COUNT],
                          const bench_accuracy *noise)
{
    FILE *q_csv = bench_open_csv(c, "quality.csv");
    if (!q_csv)
        return;
    fprintf(q_csv, "backend,level,physics_ms_per_sim_s,surface_ms_per_frame,cost_ms_per_sim_s,"
                   "frame_cpu_ms,frame_noise_ms,peak_rss_mb,triangles_per_frame,"
                   "mean_height_cm,w1_height_cm,err_height,mean_blobs,err_blobs,mean_rise_cm_s,"
                   "w1_rise_cm_s,err_rise,mean_fall_cm_s,w1_fall_cm_s,err_fall,err_longrun,"
                   "volume_ratio,outside_glass,non_finite,long_cpu_s,long_run_s,samples,"
                   "volume_worst,smoothness,aspect_rise,aspect_fall,contact_max_cm,"
                   "contact_median_cm,pool_cover,err_lo,err_hi,runs,pool_lifted,bulb_bare\n");
    printf("\nquality levels: cost, and long-run statistics against ultra over %.0f simulated "
           "s\n  %-10s %-7s %12s %10s %9s %8s %8s %8s %8s %9s %16s %4s %8s %s\n", c->long_run,
           "backend", "level", "cost ms/s", "x ultra", "frame ms", "height", "blobs", "rise",
           "fall", "long-run", "90% interval", "runs", "volume", "invariants");
    int worst_invariants = 0;
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            const bench_level_cost *r = &cost[b][q];
            const bench_accuracy *a = &acc[b][q];
            if (a->outside_glass || a->non_finite)
                worst_invariants = 1;
            char iv[48];
            printf("  %-10s %-7s %12.1f %10.1f %9.1f %7.1f%% %7.1f%% %7.1f%% %7.1f%% %8.1f%% "
                   "%16s %4.0f %8.3f %llu,%llu\n", names[b], lava_cli_quality_name((lava_quality)q),
                   bench_level_cost_ms(r), ultra_ratio(cost[b], q), r->frame_cpu_ms,
                   100 * a->err_height, 100 * a->err_blobs, 100 * a->err_rise,
                   100 * a->err_fall, 100 * a->err_longrun, interval(iv, sizeof iv, a), a->runs,
                   a->volume_ratio,
                   (unsigned long long)a->outside_glass, (unsigned long long)a->non_finite);
            write_quality_row(q_csv, names[b], lava_cli_quality_name((lava_quality)q), r, a);
        }
    for (int b = 0; b < n; b++) {
        char level[64];
        snprintf(level, sizeof level, "%s-seed%d",
                 lava_cli_quality_name(bench_default_level(names[b])), BENCH_SEED + 1);
        write_quality_row(q_csv, names[b], level, NULL, &noise[b]);
    }
    fclose(q_csv);
    printf("  (height, rise, fall: Wasserstein-1 over ultra's mean; blobs: relative error of "
           "the mean count;\n   long-run: the largest of the four; volume: enclosed surface "
           "/ wax volume; invariants: outside glass, non-finite)\n");
    printf("\nhow the wax looks, drawn at the volume samples\n  %-10s %-7s %12s %10s %13s "
           "%13s %12s %15s %10s %8s %8s\n", "backend", "level", "worst blob", "smooth", "aspect rising",
           "aspect falling", "contact max", "contact median", "pool", "lifted", "bare");
    for (int b = 0; b < n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++) {
            looks_text t;
            looks(&acc[b][q], &t);
            printf("  %-10s %-7s %12s %10s %13s %13s %9s cm %12s cm %10s %8s %8s\n", names[b],
                   lava_cli_quality_name((lava_quality)q), t.volume, t.smooth, t.rise, t.fall,
                   t.contact_max, t.contact_median, t.pool, t.lifted, t.bare);
        }
    printf("  (worst blob: largest |enclosed / wax - 1| of one blob; smooth: RMS from the "
           "moment ellipsoid over the mean radius;\n   aspect: height / width; free blobs "
           "only, volume-weighted; contact: each sample's deepest interpenetration;\n   pool: "
           "share of the samples whose pool, on the bottom, holds over half the wax;\n   "
           "lifted: share with over 0.7 of the wax in one blob off the bottom, the bulb bare; "
           "bare: share with no wax over the bulb)\n");
    printf("\neach backend's default against the goal: within %.0f%% of ultra's long-run "
           "statistics (the upper end of the 90%% interval) at no more than 1/%.0f of its "
           "cost\n", 100 * LONGRUN_GOAL, COST_GOAL);
    for (int b = 0; b < n; b++) {
        int best = best_level(cost[b], acc[b]), def = (int)bench_default_level(names[b]);
        char verdict[96];
        goal_verdict(verdict, sizeof verdict, cost[b], acc[b], def);
        for (char *s = strchr(verdict, '*'); s; s = strchr(verdict, '*'))
            memmove(s, s + 1, strlen(s));
        char iv[48];
        printf("  %-10s default %s %.1f%% from ultra (90%%: %s; noise floor %.1f%%) at 1/%.1f "
               "of its cost: goal %s; best trade %s", names[b],
               lava_cli_quality_name((lava_quality)def), 100 * acc[b][def].err_longrun,
               interval(iv, sizeof iv, &acc[b][def]), 100 * noise[b].err_longrun,
               ultra_ratio(cost[b], def), verdict,
               best >= 0 ? lava_cli_quality_name((lava_quality)best) : "none");
        if (best >= 0)
            printf(" (%.1f%%, 1/%.1f)%s", 100 * acc[b][best].err_longrun,
                   ultra_ratio(cost[b], best),
                   best != def ? "  <- differs from the default" : "");
        printf("\n");
    }
    if (worst_invariants)
        printf("  INVARIANTS VIOLATED: see the invariants column\n");
}

/* The knob series: a table and knobs.csv. */
static void print_series(const bench_config *c, const char names[][64], int n,
                         const bench_series_point series[][BENCH_SERIES_MAX])
{
    FILE *csv = bench_open_csv(c, "knobs.csv");
    if (!csv)
        return;
    fprintf(csv, "backend,knob,value,default_value,err_longrun,err_lo,err_hi,err_height,"
                 "err_blobs,err_rise,err_fall,long_cpu_s,long_run_s\n");
    printf("\nthe default level with one knob changed, against ultra over %.0f simulated s\n",
           c->long_run);
    for (int b = 0; b < n; b++)
        for (int i = 0; i < BENCH_SERIES_MAX; i++) {
            const bench_series_point *pt = &series[b][i];
            const bench_accuracy *a = &pt->acc;
            if (!pt->knob[0])
                continue;
            char iv[48];
            printf("  %-10s %-10s %8g (x%-4g) long-run %6.1f%% (90%%: %s)\n", names[b],
                   pt->knob, pt->value, pt->value / pt->base, 100 * a->err_longrun,
                   interval(iv, sizeof iv, a));
            fprintf(csv, "%s,%s,%g,%g", names[b], pt->knob, pt->value, pt->base);
            const double v[] = {a->err_longrun, a->err_lo, a->err_hi, a->err_height,
                                a->err_blobs, a->err_rise, a->err_fall, a->cpu_s, a->long_run};
            for (size_t k = 0; k < sizeof v / sizeof v[0]; k++)
                num(csv, a->done, k < 7 ? "%.5f" : "%.1f", v[k]);
            fputc('\n', csv);
        }
    fclose(csv);
}

static void print_convergence(const bench_config *c, const char names[][64], int n,
                              const bench_convergence *conv)
{
    FILE *cv_csv = bench_open_csv(c, "convergence.csv");
    if (!cv_csv)
        return;
    fprintf(cv_csv, "backend,knob,step_s,rms_cm,order,reference_step_s\n");
    printf("\ntrajectory error after %.0f s from one state against a 4x finer step\n", 1.0);
    for (int b = 0; b < n; b++)
        for (int k = 0; k < conv[b].count; k++) {
            printf("  %-10s %-10s step %-10.3g RMS %-12.4g order %.2f\n", names[b],
                   conv[b].knob, conv[b].step[k], conv[b].rms[k], conv[b].order[k]);
            fprintf(cv_csv, "%s,%s,%.6g,%.6g,%.4f,%.6g\n", names[b], conv[b].knob,
                    conv[b].step[k], conv[b].rms[k], conv[b].order[k], conv[b].finest);
        }
    fclose(cv_csv);
}

static void print_balls(const bench_config *c, const bench_ball_error *ball, int balls)
{
    FILE *ball_csv = bench_open_csv(c, "surface_ball.csv");
    if (!ball_csv)
        return;
    fprintf(ball_csv, "cell_cm,volume_error,hausdorff_cm,triangles\n");
    printf("\nsurface: one analytic ball against grid cell\n");
    for (int i = 0; i < balls; i++) {
        printf("  cell %-6.3g volume %+8.3f%%  Hausdorff %.4f cm (%.3f cells)  %u "
               "triangles\n", ball[i].cell, 100 * ball[i].volume_error, ball[i].hausdorff,
               ball[i].hausdorff / ball[i].cell, ball[i].triangles);
        fprintf(ball_csv, "%.4g,%.6f,%.6f,%u\n", ball[i].cell, ball[i].volume_error,
                ball[i].hausdorff, ball[i].triangles);
    }
    fclose(ball_csv);
}

void bench_report_tables(const bench_config *c, const bench_figures *fig)
{
    if (c->sections & BENCH_COSTS)
        print_costs(c, fig->names, fig->n, fig->cost);
    if (c->sections & (BENCH_COSTS | BENCH_LONG))
        print_quality(c, fig->names, fig->n, fig->cost, fig->acc, fig->noise);
    if (c->sections & BENCH_LONG)
        print_series(c, fig->names, fig->n, fig->series);
    if (c->sections & BENCH_CONV)
        print_convergence(c, fig->names, fig->n, fig->conv);
    if (c->sections & BENCH_SURFACE)
        print_balls(c, fig->ball, fig->balls);
}

void bench_report_summary(const bench_config *c, bench_figures *fig)
{
    static bench_plot_point pts[BENCH_MAX_BACKENDS][LAVA_QUALITY_COUNT];
    for (int b = 0; b < fig->n; b++)
        for (int q = 0; q < LAVA_QUALITY_COUNT; q++)
            pts[b][q] = (bench_plot_point){bench_level_cost_ms(&fig->cost[b][q]),
                                           fig->acc[b][q].err_longrun,
                                           q == LAVA_QUALITY_ULTRA ? NAN : fig->acc[b][q].err_lo,
                                           q == LAVA_QUALITY_ULTRA ? NAN : fig->acc[b][q].err_hi};
    char path[4096], err[8192];
    snprintf(path, sizeof path, "%s/pareto.png", c->out_dir);
    if (bench_plot_write(path, fig->names, fig->n, pts, err, sizeof err) != 0)
        bench_progress("%s", err);
    static bench_accuracy defaults[BENCH_MAX_BACKENDS];
    for (int b = 0; b < fig->n; b++)
        defaults[b] = fig->acc[b][(int)bench_default_level(fig->names[b])];
    snprintf(path, sizeof path, "%s/knobs.png", c->out_dir);
    if (bench_plot_knobs(path, fig->names, fig->n, fig->series, defaults, err, sizeof err) != 0)
        bench_progress("%s", err);
    char *md = NULL;
    size_t md_len = 0;
    FILE *mf = open_memstream(&md, &md_len);
    if (!mf)
        return;
    write_markdown(mf, fig->names, fig->n, fig->cost, fig->acc, fig->noise, fig->series,
                   fig->conv, fig->ball, fig->balls, fig->runs);
    fclose(mf);
    snprintf(path, sizeof path, "%s/summary.md", c->out_dir);
    FILE *sf = fopen(path, "w");
    if (sf) {
        fputs(md, sf);
        fclose(sf);
    }
    if (c->doc && update_doc(c->doc, md) != 0)
        bench_progress("%s: not updated", c->doc);
    free(md);
}
