/* The program's lamp changes while it runs: the next theme or backend, a theme file saved
   again, and a stand-in backend when the theme's is missing. */
#include "app_private.h"

typedef struct theme_paths { char (*paths)[4096]; int count, capacity; } theme_paths;

typedef struct backend_names { char names[64][64]; int count; } backend_names;

static void collect_theme(void *user, const char *path)
{
    theme_paths *tp = user;
    if (tp->count == tp->capacity) {
        int cap = tp->capacity ? tp->capacity * 2 : 16;
        void *p = realloc(tp->paths, (size_t)cap * sizeof tp->paths[0]);
        if (!p)
            return;
        tp->paths = p;
        tp->capacity = cap;
    }
    snprintf(tp->paths[tp->count++], sizeof tp->paths[0], "%s", path);
}

/* The widget keeps a theme by name when the search path finds it under that name, else by
   path (a theme given as a file). */
void lava_app_remember_theme(lava_app *a)
{
    char found[4096], err[256];
    if (lava_theme_find(a->s.theme.name, found, sizeof found, err, sizeof err) == 0 &&
        strcmp(found, a->s.theme.path) == 0)
        snprintf(a->ws.theme, sizeof a->ws.theme, "%s", a->s.theme.name);
    else
        snprintf(a->ws.theme, sizeof a->ws.theme, "%s", a->s.theme.path);
}

/* Puts theme t in place, with a new simulation in its bottle, and watches its file.
   Returns 0, or -1 with the old theme and simulation still running. */
static int switch_theme(lava_app *a, const lava_theme *t)
{
    static lava_theme previous; /* large: keep it off the stack */
    previous = a->s.theme;
    lava_sim *previous_sim = a->s.sim;
    lava_param_values previous_values = a->s.values;
    a->s.theme = *t;
    a->s.sim = NULL;
    if (lava_app_create_sim(a) != 0) {
        a->s.theme = previous;
        a->s.sim = previous_sim;
        a->s.values = previous_values;
        lava_session_make_lamp(&a->s);
        return -1;
    }
    a->s.backend->destroy(previous_sim);
    lava_app_warm_up(a);
    lava_app_rebuild_lamp(a);
    fprintf(stderr, "lavalamp: theme %s (%s)\n", a->s.theme.name, a->s.theme.path);
    lava_app_remember_theme(a);
    lava_app_widget_changed(a);
    if (strcmp(a->theme_watch.path, a->s.theme.path) != 0)
        lava_watch_file(&a->theme_watch, a->s.theme.path);
    return 0;
}

/* T: the next theme in name order; the simulation restarts in the new bottle. A theme that
   fails to load is reported and skipped. */
void lava_app_next_theme(lava_app *a)
{
    theme_paths tp = {0};
    lava_theme_list(collect_theme, &tp);
    int current = -1;
    for (int i = 0; i < tp.count; i++)
        if (strcmp(tp.paths[i], a->s.theme.path) == 0)
            current = i;
    static lava_theme candidate;
    for (int k = 1; k <= tp.count; k++) {
        const char *path = tp.paths[(current + k + tp.count) % tp.count];
        char err[8192];
        if (lava_theme_load(path, &candidate, err, sizeof err, lava_app_warn_to_stderr,
                            NULL) != 0) {
            lava_app_error("%s", err);
            continue;
        }
        if (switch_theme(a, &candidate) == 0)
            break;
    }
    free(tp.paths);
}

/* The theme's file was saved: load it again. A broken edit is reported (FILE:LINE: ...)
   and the lamp goes on with the theme it had. */
void lava_app_reload_theme_if_changed(lava_app *a)
{
    if (!lava_watch_changed(&a->theme_watch))
        return;
    static lava_theme candidate;
    char err[8192];
    if (lava_theme_load(a->theme_watch.path, &candidate, err, sizeof err, lava_app_warn_to_stderr,
                        NULL) != 0) {
        lava_app_error("%s (the lamp keeps the theme it had)", err);
        return;
    }
    if (switch_theme(a, &candidate) != 0)
        lava_app_error("%s: the lamp keeps the theme it had", a->theme_watch.path);
}

static void collect_backend(void *user, const lava_plugin *p)
{
    backend_names *bn = user;
    if (bn->count < 64)
        snprintf(bn->names[bn->count++], sizeof bn->names[0], "%s", p->backend.name);
}

/* B: the next backend in name order, for the same lamp; one that cannot load, or refuses
   the theme's or the command line's parameters, is reported and skipped. */
void lava_app_next_backend(lava_app *a)
{
    static backend_names bn;
    bn.count = 0;
    lava_plugin_list(a->opt->backend_dir, collect_backend, NULL, &bn);
    int current = -1;
    for (int i = 0; i < bn.count; i++)
        if (strcmp(bn.names[i], a->s.backend->name) == 0)
            current = i;
    int tries = current >= 0 ? bn.count - 1 : bn.count;
    for (int k = 1; k <= tries; k++) {
        const char *name = bn.names[(current + k + bn.count) % bn.count];
        static lava_plugin candidate;
        char err[16384];
        if (lava_plugin_find(name, a->opt->backend_dir, &candidate, err, sizeof err) != 0) {
            lava_app_error("%s", err);
            continue;
        }
        lava_plugin previous = a->s.plugin;
        lava_sim *previous_sim = a->s.sim;
        lava_param_values previous_values = a->s.values;
        a->s.plugin = candidate;
        a->s.backend = &a->s.plugin.backend;
        a->s.sim = NULL;
        if (lava_app_create_sim(a) != 0) {
            lava_plugin_close(&a->s.plugin);
            a->s.plugin = previous;
            a->s.backend = &a->s.plugin.backend;
            a->s.sim = previous_sim;
            a->s.values = previous_values;
            continue;
        }
        previous.backend.destroy(previous_sim);
        lava_plugin_close(&previous);
        lava_app_warm_up(a);
        a->planar_view = 0;
        a->grid_said = 0;
        fprintf(stderr, "lavalamp: backend %s (%s), quality %s\n", a->s.backend->name,
                a->s.plugin.path, lava_app_quality_in_use(a));
        snprintf(a->ws.backend, sizeof a->ws.backend, "%s", a->s.backend->name);
        lava_app_widget_changed(a);
        break;
    }
}

/* The theme's backend is not there: the first usable one in name order runs instead, so a
   lamp (a screensaver) still starts. Returns 0, or -1 if none could. */
int lava_app_fall_back_backend(lava_app *a, const char *missing)
{
    static backend_names bn;
    bn.count = 0;
    lava_plugin_list(a->opt->backend_dir, collect_backend, NULL, &bn);
    for (int i = 0; i < bn.count; i++) {
        char err[16384];
        if (strcmp(bn.names[i], missing) == 0 ||
            lava_plugin_find(bn.names[i], a->opt->backend_dir, &a->s.plugin, err, sizeof err) != 0)
            continue;
        a->s.backend = &a->s.plugin.backend;
        if (lava_app_create_sim(a) == 0) {
            fprintf(stderr, "lavalamp: theme %s asks for backend '%s'; using '%s' (%s) instead\n",
                    a->s.theme.name, missing, a->s.backend->name, a->s.plugin.path);
            return 0;
        }
        lava_plugin_close(&a->s.plugin);
        a->s.backend = NULL;
    }
    lava_app_error("no other backend could run theme %s either", a->s.theme.name);
    return -1;
}
