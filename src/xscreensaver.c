/* `lavalamp --xscreensaver-add`: puts the lamp into the user's xscreensaver list.
   xscreensaver builds a user's hacks from the `programs` resource: ~/.xscreensaver's when it
   has one, else the app-defaults file's, which belongs to the xscreensaver package and lists
   only its own hacks. So a hack from another package appears only once it is in the user's
   own list: this adds one line there, keeping every other byte, or, for a user without the
   file, writes one whose list is the defaults' with the lamp first. */
#include "xscreensaver.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "files.h"
#include "lavalamp/error.h"

#define XSS_FILE_MAX (1024 * 1024)

/* The start of the `programs` resource's line in text ("programs:" or "*programs:" at the
   start of a line), pointing just past its colon; NULL when there is none. */
static const char *programs_value(const char *text)
{
    for (const char *line = text; line && *line;) {
        const char *p = line;
        if (*p == '*')
            p++;
        if (strncmp(p, "programs:", 9) == 0)
            return p + 9;
        line = strchr(line, '\n');
        if (line)
            line++;
    }
    return NULL;
}

/* The end of the resource whose value starts at value: past the first line that does not
   end in a backslash. */
static const char *resource_end(const char *value)
{
    const char *p = value;
    for (;;) {
        const char *nl = strchr(p, '\n');
        if (!nl)
            return p + strlen(p);
        if (nl == p || nl[-1] != '\\')
            return nl + 1;
        p = nl + 1;
    }
}

/* Whether the list already runs a lavalamp. */
static int lists_lavalamp(const char *value, const char *end)
{
    for (const char *p = value; p + 8 <= end; p++)
        if (strncmp(p, "lavalamp", 8) == 0)
            return 1;
    return 0;
}

int lava_xscreensaver_add(const char *user_file, const char *const *defaults, const char *command,
                          char *msg, size_t n)
{
    char *text = NULL, err[4096 + 256];
    size_t len = 0;
    const char *source = user_file;
    int fresh = lava_file_read(user_file, XSS_FILE_MAX, "xscreensaver's settings", &text, &len,
                               err, sizeof err) != 0;
    if (fresh && errno != ENOENT)
        return lava_fail(msg, n, "%s", err);
    if (fresh) {
        for (int i = 0; defaults[i] && !text; i++)
            if (lava_file_read(defaults[i], XSS_FILE_MAX, "xscreensaver's defaults", &text, &len,
                               err, sizeof err) == 0)
                source = defaults[i];
        if (!text)
            return lava_fail(msg, n, "%s does not exist and xscreensaver's defaults were not "
                             "found (is xscreensaver installed?)", user_file);
    }
    const char *value = programs_value(text);
    if (!value) {
        free(text);
        return lava_fail(msg, n, "%s has no programs list", source);
    }
    const char *end = resource_end(value);
    if (lists_lavalamp(value, end)) {
        free(text);
        lava_fail(msg, n, "%s already lists lavalamp", source);
        return 1;
    }
    /* Right after "programs:", a continued line of its own: whatever followed the colon
       (more whitespace, the first entry, a lone backslash) follows it unchanged. */
    char entry[4096 + 64];
    snprintf(entry, sizeof entry, "\t\t\t\t\t\t\t      \\\n  GL: \t\t\t\t%s --root\t\t\t    \\n\\\n",
             command);
    lava_file_out out;
    if (lava_file_out_begin(&out, user_file, 1, err, sizeof err) != 0) {
        free(text);
        return lava_fail(msg, n, "%s", err);
    }
    if (fresh) {
        fputs("# Written by lavalamp --xscreensaver-add: the programs of xscreensaver's "
              "defaults,\n# with lavalamp first. xscreensaver-settings keeps it up to date "
              "from here on.\n", out.f);
        fputs("programs:", out.f);
        fputs(entry, out.f);
        fwrite(value, 1, (size_t)(end - value), out.f);
    } else {
        fwrite(text, 1, (size_t)(value - text), out.f);
        fputs(entry, out.f);
        fwrite(value, 1, len - (size_t)(value - text), out.f);
    }
    free(text);
    if (lava_file_out_commit(&out, err, sizeof err) != 0)
        return lava_fail(msg, n, "%s", err);
    snprintf(msg, n, "%s %s with \"GL: %s --root\" first in its programs; choose \"Lavalamp\" "
             "in xscreensaver-settings", fresh ? "wrote" : "updated", user_file, command);
    return 0;
}
