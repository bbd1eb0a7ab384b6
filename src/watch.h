/* Notices when one file is written or replaced (inotify on its directory, so an editor that
   saves by writing a new file and renaming it over the old one is seen too). */
#ifndef LAVA_WATCH_H
#define LAVA_WATCH_H

typedef struct lava_watch {
    int active;             /* 0: watching nothing (a zeroed lava_watch is such a one) */
    int fd;                 /* inotify descriptor while active */
    char path[4096];        /* the file watched */
    char name[256];         /* its last component, matched against events */
} lava_watch;

/* Starts watching path, replacing what w watched before. Returns 0, or -1 (w then watches
   nothing: a lamp without reload still runs). */
int lava_watch_file(lava_watch *w, const char *path);

/* 1 if the file was written (closed after writing) or replaced since the last call; never
   blocks. */
int lava_watch_changed(lava_watch *w);

void lava_watch_close(lava_watch *w);

#endif
