/* The help, made from the option table (lava_cli_option_table) through cli.h alone: one
   entry per option in its section, then the keys, files and exit status as text. */
#include "cli.h"

#include <string.h>

static const char *const lava_cli_help_sections[LAVA_CLI_SECTION_COUNT] = {"Lamp", "Display"};

void lava_cli_usage(FILE *out, const char *program)
{
    fprintf(out, "usage: %s [--theme NAME|PATH] [--backend NAME] [--set KEY=VALUE]... "
            "[--window|--fullscreen|--widget|--root|--window-id ID|--headless] [options]   "
            "(--help for all)\n", program);
}

/* A help entry: the heading in a 20-column field (or a line of its own when wider), then
   the text's lines, each after the same indent. */
static void lava_cli_help_entry(FILE *out, const char *heading, const char *text)
{
    if (strlen(heading) > 20)
        fprintf(out, "  %s\n%23s", heading, "");
    else
        fprintf(out, "  %-20s ", heading);
    for (const char *p = text;;) {
        size_t len = strcspn(p, "\n");
        fprintf(out, "%.*s\n", (int)len, p);
        p += len;
        if (!*p++)
            break;
        fprintf(out, "%23s", "");
    }
}

/* One option: "-h, --help", "--theme NAME|PATH" or "-B N", then its help. */
static void lava_cli_help_option(FILE *out, const lava_cli_option *o)
{
    char heading[64];
    size_t k = 0;
    if (o->letter)
        k += (size_t)snprintf(heading, sizeof heading, "-%c%s", o->letter,
                              o->long_name ? ", " : "");
    if (o->long_name)
        k += (size_t)snprintf(heading + k, sizeof heading - k, "%s", o->long_name);
    if (o->metavar)
        snprintf(heading + k, sizeof heading - k, " %s", o->metavar);
    lava_cli_help_entry(out, heading, o->help);
}

/* The single-dash forms, as one entry at the end of their section. */
static void lava_cli_help_xss_forms(FILE *out, const lava_cli_option *options, size_t count)
{
    char heading[256];
    size_t k = 0;
    for (size_t i = 0; i < count; i++) {
        const lava_cli_option *o = &options[i];
        if ((o->flags & LAVA_CLI_XSS_FORM) && k < sizeof heading)
            k += (size_t)snprintf(heading + k, sizeof heading - k, "%s%s", k ? " " : "",
                                  o->long_name + 1);
    }
    lava_cli_help_entry(out, heading, "single-dash forms, as xscreensaver writes them");
}

static const char lava_cli_help_tail[] =
"\n"
"Keys (window, fullscreen, widget):\n"
"  left-drag, arrows    rotate around the lamp (widget: left-drag moves the window)\n"
"  right-drag, wheel    zoom (widget: a right click, or M, opens its menu: next theme,\n"
"                       next backend, always on top, quit)\n"
"  P pause   R diagnostics   F fullscreen   T next theme   B next backend   Q or Esc quit\n"
"  O (widget) always on top or not\n"
"  A / Z raise / lower the iso threshold (2D wax; 3D wax keeps its volume)\n"
"  S / X grow / shrink the surface grid cells\n"
"  G show the surface grid (the cells the wax surface passes through)\n"
"  With --saver any key, button or pointer motion quits; --root and --window-id read no\n"
"  input at all (xscreensaver handles it).\n"
"\n"
"Files and environment:\n"
"  $XDG_CONFIG_HOME/lavalamp/themes/*.cfg   your themes (default ~/.config/lavalamp/themes)\n"
"  $XDG_CONFIG_HOME/lavalamp/widget.cfg     the widget's position, size, theme, backend\n"
"  $XDG_DATA_DIRS/lavalamp/themes/*.cfg     system themes\n"
"  $LAVALAMP_BACKEND_PATH                   colon-separated extra backend directories\n"
"  $XSCREENSAVER_WINDOW                     the window --root draws into (set by xscreensaver)\n"
"\n"
"Exit status: 0 success (also when the window drawn into goes away), 1 failure, 2 bad\n"
"command line or unusable backend, 128+N a headless run cut short by signal N (143 for\n"
"SIGTERM).\n";

void lava_cli_help(FILE *out, const char *program)
{
    size_t count;
    const lava_cli_option *options = lava_cli_option_table(&count);
    lava_cli_usage(out, program);
    fputs("\nA real-time 3D lava lamp: wax heated by the bulb rises, splits, collides, cools and "
          "sinks.\n", out);
    for (int s = 0; s < LAVA_CLI_SECTION_COUNT; s++) {
        fprintf(out, "\n%s:\n", lava_cli_help_sections[s]);
        for (size_t i = 0; i < count; i++)
            if (options[i].section == (lava_cli_section)s)
                lava_cli_help_option(out, &options[i]);
        if (s == LAVA_CLI_SECTION_DISPLAY)
            lava_cli_help_xss_forms(out, options, count);
    }
    fputs(lava_cli_help_tail, out);
}
