/* Files the program reads and writes on the user's behalf, with the same care for each:
   - read: regular files only, opened without blocking (a FIFO would wait for a writer
     forever, deaf to SIGTERM), size-capped;
   - replaced (stills, the widget's settings): written to a temporary file beside the
     target and renamed over it, so a reader never sees half a file; a read-only target is
     not replaced, an existing one keeps its mode, a symbolic link is written through only
     when it belongs to the user, and temporary files a killed run left are cleaned;
   - streamed (--stats): a regular file, truncated only after it is opened and checked. */
#ifndef LAVA_FILES_H
#define LAVA_FILES_H

#include <stddef.h>
#include <stdio.h>
#include <sys/types.h>

/* Temporary files are DIR/.lavalamp-XXXXXX: a fixed length, so any legal name can be
   written; ones of ours older than this are what a killed run left behind. */
#define LAVA_FILE_TMP_PREFIX ".lavalamp-"
#define LAVA_FILE_STALE_SECONDS 3600

/* Reads all of path into *text (NUL-terminated, free() it) and its length into *len.
   More than max bytes is refused as "too large for WHAT". On failure, err holds
   "PATH: why" and errno the cause (ENOENT for a missing file). */
int lava_file_read(const char *path, size_t max, const char *what, char **text, size_t *len,
                   char *err, size_t n);

typedef struct lava_file_out {
    FILE *f;
    char path[4096]; /* the file replaced: the link's target for a symbolic link */
    char tmp[4096];
    int durable; /* fsync before the rename */
} lava_file_out;

/* Opens a temporary file to replace path with; write to out->f, then commit or abandon.
   Errors read "cannot write PATH: why". */
int lava_file_out_begin(lava_file_out *out, const char *path, int durable, char *err, size_t n);
int lava_file_out_commit(lava_file_out *out, char *err, size_t n);
void lava_file_out_abandon(lava_file_out *out);

/* Whether path could be replaced (its directory exists and can be written, the file
   itself is not refused): for catching a bad --output before any frame is rendered. */
int lava_file_out_check(const char *path, char *err, size_t n);

/* Opens path for a log written as the run goes (line by line), emptying what was there. */
FILE *lava_file_open_log(const char *path, char *err, size_t n);

/* Whether a and b name the same existing file (links and all). */
int lava_file_same(const char *a, const char *b);

#endif
