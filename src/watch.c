/* File change notice for theme reload: inotify on the file's directory, read without
   blocking once a frame. */
#include "watch.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <sys/inotify.h>
#include <unistd.h>

void lava_watch_close(lava_watch *w)
{
    if (w->active)
        close(w->fd);
    w->active = 0;
    w->path[0] = w->name[0] = '\0';
}

int lava_watch_file(lava_watch *w, const char *path)
{
    lava_watch_close(w);
    const char *slash = strrchr(path, '/');
    const char *name = slash ? slash + 1 : path;
    if (!name[0] || strlen(name) >= sizeof w->name || strlen(path) >= sizeof w->path)
        return -1;
    char dir[4096];
    if (slash)
        snprintf(dir, sizeof dir, "%.*s", slash == path ? 1 : (int)(slash - path), path);
    else
        snprintf(dir, sizeof dir, ".");
    int fd = inotify_init1(IN_NONBLOCK | IN_CLOEXEC);
    if (fd < 0)
        return -1;
    /* Close-after-write and rename-into: the moments the file is whole again. A plain
       modify event also comes halfway through a write, with half a theme in the file. */
    if (inotify_add_watch(fd, dir, IN_CLOSE_WRITE | IN_MOVED_TO) < 0) {
        close(fd);
        return -1;
    }
    w->active = 1;
    w->fd = fd;
    snprintf(w->path, sizeof w->path, "%s", path);
    snprintf(w->name, sizeof w->name, "%s", name);
    return 0;
}

int lava_watch_changed(lava_watch *w)
{
    if (!w->active)
        return 0;
    int changed = 0;
    _Alignas(struct inotify_event) char buf[8192];
    for (;;) {
        ssize_t got = read(w->fd, buf, sizeof buf);
        if (got < 0 && errno == EINTR)
            continue;
        if (got <= 0)
            break;
        for (char *p = buf; p < buf + got;) {
            const struct inotify_event *e = (const struct inotify_event *)p;
            if (e->len && strcmp(e->name, w->name) == 0)
                changed = 1;
            p += sizeof *e + e->len;
        }
    }
    return changed;
}
