/* Command-line options: one table (lava_cli_option_table) from which the getopt_long parser
   and the help are made; parsed into lava_options, no side effects, so tests can parse any
   argument vector. */
#ifndef LAVA_CLI_H
#define LAVA_CLI_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "lavalamp/backend.h"

#define LAVA_CLI_MAX_SETS 64

typedef enum lava_mode {
    LAVA_MODE_WINDOW,
    LAVA_MODE_FULLSCREEN,
    LAVA_MODE_HEADLESS,
    LAVA_MODE_FOREIGN,    /* someone else's window: --root, --window-id, $XSCREENSAVER_WINDOW */
    LAVA_MODE_WIDGET      /* the desk widget: small, borderless, settings kept in widget.cfg */
} lava_mode;

/* --quality: each backend's named parameter preset (lava_quality_preset), cheapest first. */
typedef enum lava_quality {
    LAVA_QUALITY_LOW,
    LAVA_QUALITY_MEDIUM,
    LAVA_QUALITY_HIGH,
    LAVA_QUALITY_ULTRA,
    LAVA_QUALITY_COUNT,
    /* No --quality: the backend's own default level (lava_backend.default_quality, resolved
       by lava_params_default_quality). `make bench` judges each backend's default
       (docs/BENCHMARKS.md) and flags one that is not its pick. */
    LAVA_QUALITY_BACKEND_DEFAULT = LAVA_QUALITY_COUNT
} lava_quality;

/* The default level of a backend that names none (ABI before 1.3). */
#define LAVA_QUALITY_FALLBACK LAVA_QUALITY_MEDIUM

/* The highest frame rate (--rate 1000, or --delay 0): on a display it means no cap at all. */
#define LAVA_RATE_AS_FAST_AS_POSSIBLE 1000.0

/* A backend or surface parameter from --set KEY=VALUE or a shorthand (-B -D -G -P -T).
   The report's -B -D -P name a role, not a key: the backend's descriptor says which of its
   parameters plays it (lava_backend.role_keys), so the key is found when the backend is. */
typedef struct lava_setting {
    char key[64];         /* empty when by_role */
    char value[64];
    char origin[80];      /* how the user wrote it, for messages: "--set particles=9" or "-P9" */
    int by_role;          /* 1: `role` picks the parameter; 0: `key` names it */
    lava_param_role role;
    int clamp;            /* a value out of range is clamped with a warning, not refused
                             (--count: a screensaver slider must not stop the lamp) */
} lava_setting;

typedef struct lava_options {
    int show_help, show_version, list_themes, list_backends;
    int xscreensaver_add;         /* --xscreensaver-add */
    const char *theme;            /* NAME or PATH; NULL: the default theme */
    const char *backend;          /* NULL: the theme's default */
    const char *backend_dir;      /* extra plugin directory, made absolute */
    char backend_dir_buf[4096];
    lava_setting sets[LAVA_CLI_MAX_SETS];
    int set_count;
    uint64_t seed;
    int seed_given;           /* --seed was on the command line */
    lava_mode mode;
    int width, height;            /* 0: the mode's default */
    int x, y, has_position;
    long frames;                  /* 0: run until quit (window) / 1 (headless) */
    const char *output;           /* headless PNG; may hold one %d */
    const char *stats;            /* --stats FILE: one CSV line per simulated second */
    int fps;
    double time_scale;
    int diagnostics;
    double rate;                  /* headless: frames per simulated second; window: fps cap */
    int rate_given;               /* --rate or --delay was on the command line */

    /* Desktop modes (docs/DESKTOP.md). */
    int root;                     /* --root: $XSCREENSAVER_WINDOW, else the (virtual) root */
    unsigned long window_id;      /* --window-id: draw into this X window (0: none) */
    int saver;                    /* --saver: hide the pointer, quit on input */
    int on_top;                   /* --on-top (widget): keep above other windows */
    long delay_us;                /* --delay: microseconds between frames, -1 if not given */
    lava_quality quality;         /* --quality (default LAVA_QUALITY_BACKEND_DEFAULT) */
    long count;                   /* --count: pieces of wax, whatever the backend calls them
                                     (particles, bodies, blobs); 0 if not given */
    double amount;                /* --amount: the level's own amount of wax times this;
                                     0: not given */
    const char *display;          /* --display: X display name, NULL for $DISPLAY */
    int look;                     /* --look: a lava_look (scene.h), or LAVA_CLI_LOOK_AUTO */
    unsigned look_off;            /* --look TIER-EFFECT...: the LAVA_EFFECT_* left out */
    int start;                    /* --start: LAVA_START_*, LAVA_START_DEFAULT if not given */
    int monitor;                  /* --monitor: 0..15, -1 if not given (every monitor) */
    int raytrace;                 /* --look raytrace (headless): the ray tracer draws */
    int samples;                  /* --samples: paths a pixel, 0 if not given */
    int threads;                  /* --threads: the tracer's, 0 for one a processor */
} lava_options;

/* --start: how the lamp's first frame finds the wax. The default is warm on a display and
   cold headless (whose frames are the documented, seeded reference). */
enum { LAVA_START_DEFAULT = -1, LAVA_START_COLD = 0, LAVA_START_WARM = 1 };

/* --look's name for the ray tracer (src/raytrace.h). */
#define LAVA_CLI_LOOK_RAYTRACE_NAME "raytrace"

/* No --look: the renderer's own choice (full on a GPU, lit on a software rasterizer). */
#define LAVA_CLI_LOOK_AUTO (-1)

#define LAVA_DEFAULT_THEME "astro"
#define LAVA_DEFAULT_WIDTH 600
#define LAVA_DEFAULT_HEIGHT 900
#define LAVA_DEFAULT_OUTPUT "lavalamp.png"
#define LAVA_WIDGET_WIDTH 200
#define LAVA_WIDGET_HEIGHT 400

/* Where an option is listed in the help (and the manual page's OPTIONS). */
typedef enum lava_cli_section {
    LAVA_CLI_SECTION_LAMP,
    LAVA_CLI_SECTION_DISPLAY,
    LAVA_CLI_SECTION_COUNT
} lava_cli_section;

/* lava_cli_option.flags */
#define LAVA_CLI_XSS_FORM 1u  /* also taken as -NAME (one dash), as xscreensaver writes it */

struct lava_cli_state;        /* the parse in progress (cli.c) */

/* One command-line option: the parser, the short-options string, the xscreensaver rewrite
   and the help are all made from the table of these; tests check the manual page and the
   xscreensaver settings page against it. */
typedef struct lava_cli_option {
    const char *long_name;    /* as typed, "--theme"; NULL for a letter-only option (-B) */
    char letter;              /* the short form's letter, 'h' for -h; 0 for none */
    const char *metavar;      /* the value's name, "NAME|PATH"; NULL: the option takes none */
    lava_cli_section section;
    unsigned flags;           /* LAVA_CLI_XSS_FORM */
    int id;                   /* what getopt_long returns for it: the letter, or above 255 */
    /* Checks the value (arg: NULL when it takes none) and stores it; 0, or -1 with the
       message in the state's error buffer. */
    int (*handle)(struct lava_cli_state *st, const struct lava_cli_option *o, const char *arg);
    const char *help;         /* the help text, '\n' between its lines */
} lava_cli_option;

/* Every option, in the order of the help; *count gets their number. */
const lava_cli_option *lava_cli_option_table(size_t *count);

/* The option a command-line word names exactly: "--theme", "-B", or a single-dash
   xscreensaver form ("-root"); NULL for any other word (abbreviations and "--set=x"
   included). */
const lava_cli_option *lava_cli_option_named(const char *word);

/* Parses argv into opt (defaults first). The single-dash long forms xscreensaver and its
   settings GUI pass (the options flagged LAVA_CLI_XSS_FORM: -root, -window-id ID, -delay N,
   ...) are taken as their -- forms. Returns 0, or -1 with a
   one-line message in err naming the bad option or value (the caller then prints it with the
   usage line, exit 2). */
int lava_cli_parse(int argc, char **argv, lava_options *opt, char *err, size_t err_size);

/* Parses an X window id as xscreensaver writes it: "0x1a00003" (hex) or "27262979"
   (decimal). Returns 0, or -1 if s is not one (or is 0, or does not fit 32 bits). */
int lava_cli_window_id(const char *s, unsigned long *id);

/* The name of a --look ("plain", "lit", "full"; "auto" for LAVA_CLI_LOOK_AUTO). */
const char *lava_cli_look_name(int look);

/* A look as --look writes it, its effects left out named after it ("full-bloom"). */
void lava_cli_look_describe(int look, unsigned off, char *out, size_t size);

/* The name of a --quality level ("low", "medium", "high", "ultra"; "default" for
   LAVA_QUALITY_BACKEND_DEFAULT). */
const char *lava_cli_quality_name(lava_quality q);

/* The one-line usage. */
void lava_cli_usage(FILE *out, const char *program);

/* Every option (from the table, by section), the keys while running, the files and
   environment variables (cli_help.c). */
void lava_cli_help(FILE *out, const char *program);

/* Expands a %d in an --output pattern with the frame number (at most one %d, or %0Nd).
   Returns 0, or -1 if the result does not fit. */
int lava_cli_output_name(const char *pattern, long frame, char *out, size_t out_size);

/* Number of %d / %0Nd conversions in an --output pattern ("%%" is a literal %), or -1 if
   it holds any other conversion. */
int lava_cli_output_conversions(const char *pattern);

/* A finite number, the whole of s (a tiny one that underflows counts): 0, or -1. The one
   reading of a number from the command line, --set values included. */
int lava_cli_parse_double(const char *s, double *out);

#endif
