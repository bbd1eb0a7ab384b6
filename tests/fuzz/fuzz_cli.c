/* Fuzz target for command-line parsing: the input split at newlines is the argument vector;
   the options must come out in range and the same on a second parse, or as a one-line error. */
#include "fuzz.h"
#include "cli.h"

#include <ctype.h>
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define FUZZ_CLI_MAX_ARGS 256

static int broken;

static void fault(const char *fmt, ...) __attribute__((format(printf, 1, 2)));
static void fault(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("fuzz_cli: invariant broken: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    broken = 1;
}

#define EXPECT(cond, ...) do { if (!(cond)) fault(__VA_ARGS__); } while (0)

static int terminated(const char *s, size_t size)
{
    return memchr(s, '\0', size) != NULL;
}

/* The --output helpers on any string: what the name generator accepts, the counter accepts,
   and a pattern the counter accepts (as the parser does) always yields a name that fits. */
static void check_pattern(const char *pattern)
{
    static char name[8192];
    int conversions = lava_cli_output_conversions(pattern);
    EXPECT(conversions >= -1, "conversions(\"%.100s\") = %d", pattern, conversions);
    long frames[] = { 0, 7, 100000000, LONG_MAX, -1 };
    for (size_t i = 0; i < sizeof frames / sizeof frames[0]; i++) {
        int rc = lava_cli_output_name(pattern, frames[i], name, sizeof name);
        if (rc == 0) {
            EXPECT(strlen(name) < sizeof name, "name overflows");
            EXPECT(conversions >= 0, "output_name accepts \"%.100s\" but conversions says %d",
                   pattern, conversions);
        } else if (conversions == 0 || conversions == 1) {
            EXPECT(strlen(pattern) + 24 >= sizeof name, "output_name refuses \"%.100s\" "
                   "(frame %ld) though conversions counts %d", pattern, frames[i], conversions);
        }
        /* Short buffers: refused or terminated inside them, never overrun. */
        for (size_t size = 1; size <= 8; size++) {
            char small[8 + 1];
            small[size] = '#';
            if (lava_cli_output_name(pattern, frames[i], small, size) == 0)
                EXPECT(strlen(small) < size, "output_name overran a %zu-byte buffer", size);
            EXPECT(small[size] == '#', "output_name wrote past a %zu-byte buffer", size);
        }
    }
}

static void check_options(const lava_options *o)
{
    EXPECT(o->mode >= LAVA_MODE_WINDOW && o->mode <= LAVA_MODE_WIDGET, "mode %d", (int)o->mode);
    EXPECT(((o->quality >= LAVA_QUALITY_LOW && o->quality <= LAVA_QUALITY_ULTRA) ||
            o->quality == LAVA_QUALITY_BACKEND_DEFAULT) &&
           lava_cli_quality_name(o->quality) != NULL, "quality %d", (int)o->quality);
    EXPECT(o->delay_us >= -1, "delay %ld us", o->delay_us);
    EXPECT(o->window_id <= 0xffffffffUL, "window id %lu", o->window_id);
    EXPECT((o->width == 0) == (o->height == 0), "size %dx%d", o->width, o->height);
    EXPECT(o->width == 0 || (o->width >= 16 && o->width <= 16384 && o->height >= 16 &&
                             o->height <= 16384), "size %dx%d", o->width, o->height);
    EXPECT(!o->has_position || (o->x >= -100000 && o->x <= 100000 && o->y >= -100000 &&
                                o->y <= 100000), "position %+d%+d", o->x, o->y);
    EXPECT(o->frames == 0 || (o->frames >= 1 && o->frames <= 100000000), "frames %ld",
           o->frames);
    EXPECT(isfinite(o->time_scale) && o->time_scale >= 0.01 && o->time_scale <= 1000.0,
           "time scale %g", o->time_scale);
    EXPECT(isfinite(o->rate) && o->rate >= 1.0 && o->rate <= 1000.0, "rate %g", o->rate);
    EXPECT(o->amount == 0.0 || (o->amount >= 0.1 && o->amount <= 10.0), "amount %g",
           o->amount);
    EXPECT(!(o->amount != 0.0 && o->count), "both --count %ld and --amount %g", o->count,
           o->amount);
    EXPECT(o->set_count >= 0 && o->set_count <= LAVA_CLI_MAX_SETS, "set_count %d",
           o->set_count);
    for (int i = 0; i < o->set_count && i < LAVA_CLI_MAX_SETS; i++) {
        const lava_setting *s = &o->sets[i];
        EXPECT(terminated(s->key, sizeof s->key) && terminated(s->value, sizeof s->value) &&
               terminated(s->origin, sizeof s->origin), "setting %d unterminated", i);
        /* -B -D -P name a role, not a key; everything else names a key. */
        EXPECT(s->by_role == (s->key[0] == '\0'), "setting %d: key \"%s\" with by_role %d", i,
               s->key, s->by_role);
        EXPECT(!s->by_role || ((int)s->role >= 0 && s->role < LAVA_ROLE_COUNT),
               "setting %d: role %d", i, (int)s->role);
        for (const char *p = s->key; *p; p++)
            EXPECT(islower((unsigned char)*p) || isdigit((unsigned char)*p) || *p == '_',
                   "setting %d: key \"%s\"", i, s->key);
        char *end;
        double v = strtod(s->value, &end);
        EXPECT(s->value[0] && *end == '\0' && isfinite(v), "setting %d: value \"%s\"", i,
               s->value);
    }
    EXPECT(!o->theme || o->theme[0], "empty theme");
    if (o->backend) {
        size_t n = strlen(o->backend);
        EXPECT(n >= 1 && n <= 63, "backend name of %zu characters", n);
    }
    EXPECT(!o->backend_dir || (o->backend_dir == o->backend_dir_buf &&
                               o->backend_dir[0] == '/'), "backend dir not absolute");
    EXPECT(!o->stats || o->stats[0], "empty stats file name");
    if (o->output) {
        size_t n = strlen(o->output);
        EXPECT(n > 4 && strcasecmp(o->output + n - 4, ".png") == 0, "output \"%.100s\"",
               o->output);
        int c = lava_cli_output_conversions(o->output);
        EXPECT(c == 0 || c == 1, "output \"%.100s\" has %d conversions", o->output, c);
    }
}

int lava_fuzz_cli(const uint8_t *data, size_t size)
{
    static char program[] = "lavalamp";
    static lava_options first, second;
    char *text = malloc(size + 1);
    if (!text)
        return 0;
    if (size)
        memcpy(text, data, size);
    text[size] = '\0';
    broken = 0;

    /* One argument per line; a last empty line is the file's final newline, not an argument.
       Lines past the limit are dropped, so no argument holds a newline. */
    char *argv[FUZZ_CLI_MAX_ARGS + 2], *again[FUZZ_CLI_MAX_ARGS + 2];
    int argc = 0;
    argv[argc++] = program;
    char *p = text, *end = text + size;
    for (;;) {
        argv[argc++] = p;
        char *nl = memchr(p, '\n', (size_t)(end - p));
        if (nl)
            *nl = '\0';
        if (!nl || argc > FUZZ_CLI_MAX_ARGS)
            break;
        p = nl + 1;
    }
    if (argv[argc - 1] == end)
        argc--;
    argv[argc] = NULL;
    memcpy(again, argv, sizeof argv[0] * (size_t)(argc + 1));

    char err[512], err2[512];
    int rc = lava_cli_parse(argc, argv, &first, err, sizeof err);
    EXPECT(rc == 0 || rc == -1, "returned %d", rc);
    if (rc == 0) {
        check_options(&first);
    } else {
        EXPECT(terminated(err, sizeof err) && err[0], "empty or unterminated error");
        EXPECT(!strchr(err, '\n'), "error of more than one line: %.200s", err);
    }

    /* getopt keeps state between calls; lava_cli_parse must reset it. */
    int rc2 = lava_cli_parse(argc, again, &second, err2, sizeof err2);
    EXPECT(rc2 == rc, "second parse returned %d, first %d", rc2, rc);
    if (rc == 0 && rc2 == 0) {
        EXPECT(!first.backend_dir == !second.backend_dir &&
               (!first.backend_dir || strcmp(first.backend_dir, second.backend_dir) == 0),
               "backend dir differs");
        first.backend_dir = second.backend_dir = NULL;
        EXPECT(memcmp(&first, &second, sizeof first) == 0, "second parse differs");
    } else if (rc != 0 && rc2 != 0) {
        EXPECT(strcmp(err, err2) == 0, "second parse's error differs: \"%s\" vs \"%s\"", err,
               err2);
    }

    for (int i = 1; i < argc; i++) {
        check_pattern(again[i]);
        unsigned long id = 0;
        if (lava_cli_window_id(again[i], &id) == 0)
            EXPECT(id > 0 && id <= 0xffffffffUL, "window id \"%.40s\" read as %lu", again[i],
                   id);
    }
    free(text);
    return broken;
}

#ifdef LAVA_LIBFUZZER
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* libFuzzer's entry: a broken invariant is a crash, so the input is kept as an artifact. */
int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (lava_fuzz_cli(data, size) != 0)
        abort();
    return 0;
}
#endif
