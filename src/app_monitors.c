/* One lamp per monitor. Fullscreen (and the saver) or the root window on a screen of several
   monitors: this process covers (or draws on) the primary one and starts one more of itself
   for each other monitor (--monitor N, a seed of its own, so no two show the same lamp), as
   xscreensaver runs one hack per head. Each lamp then costs what one lamp costs, on its own
   core where there is one, and any of them quitting by the user's hand (a key, or motion
   under --saver) ends them all. */
#include "app_private.h"

#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#define STOP_WAIT_SECONDS 3.0   /* after SIGTERM, then SIGKILL */

/* The command line for monitor `monitor`: this one without --stats (one file, one writer),
   then --monitor and --seed, which win over any earlier ones. */
static char **monitor_argv(const lava_app *a, int monitor, uint64_t seed, char *monitor_arg,
                           char *seed_arg)
{
    char **args = calloc((size_t)a->argc + 6, sizeof *args);
    if (!args)
        return NULL;
    int n = 0;
    for (int i = 0; i < a->argc; i++) {
        const char *arg = a->argv[i];
        if (i > 0 && (strcmp(arg, "--stats") == 0 || strcmp(arg, "-stats") == 0)) {
            i++;
            continue;
        }
        if (i > 0 && strncmp(arg, "--stats=", 8) == 0)
            continue;
        args[n++] = (char *)arg;
    }
    snprintf(monitor_arg, 16, "%d", monitor);
    snprintf(seed_arg, 32, "%llu", (unsigned long long)seed);
    args[n++] = "--monitor";
    args[n++] = monitor_arg;
    args[n++] = "--seed";
    args[n++] = seed_arg;
    args[n] = NULL;
    return args;
}

void lava_app_start_monitor_lamps(lava_app *a)
{
    const lava_options *o = a->opt;
    if (!a->lamp_a_monitor || !a->vm->monitor_count)
        return;
    int count = a->vm->monitor_count(a->video);
    if (count > LAVA_APP_MAX_MONITORS)
        count = LAVA_APP_MAX_MONITORS;
    pid_t parent = getpid();
    for (int m = 1; m < count; m++) {
        /* With --seed the show replays: seed, seed + 1, ... one a monitor. */
        uint64_t seed = o->seed_given ? o->seed + (uint64_t)m : lava_app_fresh_seed();
        char monitor_arg[16], seed_arg[32];
        char **args = monitor_argv(a, m, seed, monitor_arg, seed_arg);
        if (!args) {
            lava_app_error("out of memory starting the lamp for monitor %d", m);
            continue;
        }
        fflush(NULL);
        pid_t pid = fork();
        if (pid == 0) {
            /* Gone with this process, however it ends. */
            prctl(PR_SET_PDEATHSIG, SIGTERM);
            if (getppid() != parent)
                _exit(0);
            execv("/proc/self/exe", args);
            _exit(127);
        }
        free(args);
        if (pid < 0) {
            lava_app_error("cannot start the lamp for monitor %d: %s", m, strerror(errno));
            continue;
        }
        a->monitor_pids[a->monitor_lamps] = pid;
        a->monitor_of[a->monitor_lamps] = m;
        a->monitor_lamps++;
    }
    if (a->monitor_lamps && (o->fps || o->diagnostics))
        fprintf(stderr, "lavalamp: %d monitors: this lamp on monitor 0, %d more started\n",
                count, a->monitor_lamps);
}

/* Forgets lamp i (it has ended). */
static void forget(lava_app *a, int i)
{
    a->monitor_lamps--;
    a->monitor_pids[i] = a->monitor_pids[a->monitor_lamps];
    a->monitor_of[i] = a->monitor_of[a->monitor_lamps];
}

void lava_app_check_monitor_lamps(lava_app *a)
{
    for (int i = 0; i < a->monitor_lamps; i++) {
        int status;
        if (waitpid(a->monitor_pids[i], &status, WNOHANG) != a->monitor_pids[i])
            continue;
        int monitor = a->monitor_of[i];
        forget(a, i--);
        if (WIFEXITED(status) && WEXITSTATUS(status) == 0) {
            a->quit = 1;   /* the user quit on that monitor: every lamp goes */
        } else if (WIFEXITED(status)) {
            lava_app_error("the lamp on monitor %d ended with status %d", monitor,
                           WEXITSTATUS(status));
        } else if (WIFSIGNALED(status)) {
            lava_app_error("the lamp on monitor %d ended by signal %d", monitor,
                           WTERMSIG(status));
        }
    }
}

void lava_app_stop_monitor_lamps(lava_app *a)
{
    for (int i = 0; i < a->monitor_lamps; i++)
        kill(a->monitor_pids[i], SIGTERM);
    double until = lava_app_now_seconds() + STOP_WAIT_SECONDS;
    while (a->monitor_lamps > 0) {
        for (int i = 0; i < a->monitor_lamps; i++) {
            int status;
            pid_t r = waitpid(a->monitor_pids[i], &status, WNOHANG);
            if (r == a->monitor_pids[i] || (r < 0 && errno == ECHILD))
                forget(a, i--);
        }
        if (a->monitor_lamps == 0)
            break;
        if (lava_app_now_seconds() > until) {
            for (int i = 0; i < a->monitor_lamps; i++)
                kill(a->monitor_pids[i], SIGKILL);
            until = lava_app_now_seconds() + STOP_WAIT_SECONDS;
        }
        struct timespec pause = {0, 20 * 1000 * 1000};
        nanosleep(&pause, NULL);
    }
}
