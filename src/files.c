/* Reading and writing the user's files: see files.h for the rules. */
#define _GNU_SOURCE /* O_NOFOLLOW, O_CLOEXEC and realpath in glibc's strict C11 mode */
#include "files.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "lavalamp/error.h"

/* lava_fail may touch errno (it formats); callers of lava_file_read rely on it. */
static int fail_keeping_errno(int e, char *err, size_t n, const char *fmt, const char *path,
                              const char *detail)
{
    lava_fail(err, n, fmt, path, detail);
    errno = e;
    return -1;
}

int lava_file_read(const char *path, size_t max, const char *what, char **text, size_t *len,
                   char *err, size_t n)
{
    *text = NULL;
    *len = 0;
    int fd = open(path, O_RDONLY | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    if (fd < 0)
        return fail_keeping_errno(errno, err, n, "%s: cannot read: %s", path, strerror(errno));
    struct stat st;
    if (fstat(fd, &st) != 0) {
        int e = errno;
        close(fd);
        return fail_keeping_errno(e, err, n, "%s: cannot read: %s", path, strerror(e));
    }
    if (!S_ISREG(st.st_mode)) {
        close(fd);
        if (S_ISDIR(st.st_mode))
            return fail_keeping_errno(EISDIR, err, n, "%s: cannot read: %s", path,
                                      strerror(EISDIR));
        return fail_keeping_errno(EINVAL, err, n, "%s: %s", path, "not a regular file");
    }
    /* One byte past the limit is read so that a file grown since fstat is caught too. */
    char *buf = malloc(max + 2);
    if (!buf) {
        close(fd);
        return fail_keeping_errno(ENOMEM, err, n, "%s: %s", path, "out of memory");
    }
    size_t got = 0;
    while (got <= max) {
        ssize_t r = read(fd, buf + got, max + 1 - got);
        if (r < 0 && errno == EINTR)
            continue;
        if (r < 0) {
            int e = errno;
            free(buf);
            close(fd);
            return fail_keeping_errno(e, err, n, "%s: cannot read: %s", path, strerror(e));
        }
        if (r == 0)
            break;
        got += (size_t)r;
    }
    close(fd);
    if (got > max) {
        free(buf);
        lava_fail(err, n, "%s: too large for %s (at most %zu bytes)", path, what, max);
        errno = EFBIG;
        return -1;
    }
    buf[got] = '\0';
    *text = buf;
    *len = got;
    return 0;
}

/* The directory part of path ("." when there is none). */
static void dir_of(const char *path, char *dir, size_t size)
{
    const char *slash = strrchr(path, '/');
    if (!slash) {
        snprintf(dir, size, ".");
    } else if (slash == path) {
        snprintf(dir, size, "/");
    } else {
        size_t len = (size_t)(slash - path);
        if (len >= size)
            len = size - 1;
        memcpy(dir, path, len);
        dir[len] = '\0';
    }
}

/* Explains why a file cannot be created beside path, the way a user can act on it. */
static int explain_dir(const char *path, int error, char *err, size_t n)
{
    char dir[4096];
    dir_of(path, dir, sizeof dir);
    struct stat st;
    if (stat(dir, &st) != 0) {
        if (errno == ENOENT)
            return lava_fail(err, n, "cannot write %s: directory %s does not exist", path, dir);
        if (errno == ENOTDIR)
            return lava_fail(err, n, "cannot write %s: part of %s is not a directory", path, dir);
        return lava_fail(err, n, "cannot write %s: %s: %s", path, dir, strerror(errno));
    }
    if (!S_ISDIR(st.st_mode))
        return lava_fail(err, n, "cannot write %s: %s is not a directory", path, dir);
    if (error == EACCES || error == EPERM || error == EROFS)
        return lava_fail(err, n, "cannot write %s: directory %s is not writable (%s)", path, dir,
                         strerror(error));
    return lava_fail(err, n, "cannot write %s: cannot create a file in %s: %s", path, dir,
                     strerror(error));
}

/* What writing to path would really write: path itself, or the target of a symbolic link
   the user (or root) owns. *exists and *mode describe that file. Refuses directories,
   special files, read-only files and other users' links. */
static int resolve_target(const char *path, char *target, size_t size, int *exists,
                          mode_t *mode, char *err, size_t n)
{
    size_t len = strlen(path);
    if (len == 0)
        return lava_fail(err, n, "cannot write: no file name given");
    if (len >= size - 32)
        return lava_fail(err, n, "cannot write %.64s...: path too long", path);
    if (path[len - 1] == '/')
        return lava_fail(err, n, "cannot write %s: it names a directory, not a file", path);
    snprintf(target, size, "%s", path);
    struct stat st;
    if (lstat(path, &st) != 0) {
        if (errno != ENOENT && errno != ENOTDIR)
            return lava_fail(err, n, "cannot write %s: %s", path, strerror(errno));
        mode_t mask = umask(0);
        umask(mask);
        *exists = 0;
        *mode = 0666 & ~mask;
        return 0;
    }
    if (S_ISLNK(st.st_mode)) {
        /* Another user's link (a sticky /tmp is the classic place) would aim our write at
           any file we may write: not followed. */
        if (st.st_uid != geteuid() && st.st_uid != 0)
            return lava_fail(err, n, "cannot write %s: a symbolic link owned by another user "
                             "(uid %u); not followed", path, (unsigned)st.st_uid);
        char real[PATH_MAX];
        if (!realpath(path, real))
            return lava_fail(err, n, "cannot write %s: a symbolic link to nowhere (%s)", path,
                             strerror(errno));
        if (strlen(real) >= size - 32)
            return lava_fail(err, n, "cannot write %s: its target's path is too long", path);
        snprintf(target, size, "%s", real);
        if (stat(target, &st) != 0)
            return lava_fail(err, n, "cannot write %s: %s", path, strerror(errno));
    }
    if (S_ISDIR(st.st_mode))
        return lava_fail(err, n, "cannot write %s: a directory has that name", path);
    if (!S_ISREG(st.st_mode))
        return lava_fail(err, n, "cannot write %s: not a regular file", path);
    /* Root may write anything, so the mode bits are the owner's word, not access(). */
    if ((st.st_mode & 0222) == 0 || (geteuid() != 0 && access(target, W_OK) != 0))
        return lava_fail(err, n, "cannot write %s: it is read-only (mode %04o); not replaced",
                         path, (unsigned)(st.st_mode & 07777));
    *exists = 1;
    *mode = st.st_mode & 07777;
    return 0;
}

/* Removes temporary files of ours that a killed run left in dir: once per directory and
   thread, since a sequence writes thousands of frames into one. */
static void clean_stale(const char *dir)
{
    static _Thread_local char cleaned[4096];
    if (strcmp(cleaned, dir) == 0)
        return;
    snprintf(cleaned, sizeof cleaned, "%s", dir);
    DIR *d = opendir(dir);
    if (!d)
        return;
    size_t prefix = strlen(LAVA_FILE_TMP_PREFIX);
    time_t now = time(NULL);
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strncmp(e->d_name, LAVA_FILE_TMP_PREFIX, prefix) != 0 ||
            strlen(e->d_name) != prefix + 6)
            continue;
        struct stat st;
        if (fstatat(dirfd(d), e->d_name, &st, AT_SYMLINK_NOFOLLOW) == 0 && S_ISREG(st.st_mode) &&
            st.st_uid == geteuid() && now - st.st_mtime > LAVA_FILE_STALE_SECONDS)
            unlinkat(dirfd(d), e->d_name, 0);
    }
    closedir(d);
}

int lava_file_out_begin(lava_file_out *out, const char *path, int durable, char *err, size_t n)
{
    memset(out, 0, sizeof *out);
    out->durable = durable;
    int exists;
    mode_t mode;
    if (resolve_target(path, out->path, sizeof out->path, &exists, &mode, err, n) != 0)
        return -1;
    char dir[4096];
    dir_of(out->path, dir, sizeof dir);
    /* resolve_target left 32 bytes of room past the path for this name. */
    if (snprintf(out->tmp, sizeof out->tmp, "%s/%sXXXXXX", dir, LAVA_FILE_TMP_PREFIX) >=
        (int)sizeof out->tmp)
        return lava_fail(err, n, "cannot write %.64s...: path too long", path);
    int fd = mkostemp(out->tmp, O_CLOEXEC);
    if (fd < 0) {
        int e = errno;
        out->tmp[0] = '\0';
        return explain_dir(path, e, err, n);
    }
    clean_stale(dir);
    /* mkstemp makes 0600 files: the new file gets the old one's mode, or the umask's. */
    if (fchmod(fd, mode) != 0) {
        /* Not fatal: the file is still right, only private. */
    }
    out->f = fdopen(fd, "wb");
    if (!out->f) {
        int e = errno;
        close(fd);
        unlink(out->tmp);
        out->tmp[0] = '\0';
        return lava_fail(err, n, "cannot write %s: %s", path, strerror(e));
    }
    return 0;
}

int lava_file_out_commit(lava_file_out *out, char *err, size_t n)
{
    int e = 0;
    if (fflush(out->f) != 0 || ferror(out->f))
        e = errno ? errno : EIO;
    if (!e && out->durable && fsync(fileno(out->f)) != 0)
        e = errno;
    if (fclose(out->f) != 0 && !e)
        e = errno;
    out->f = NULL;
    if (!e && rename(out->tmp, out->path) != 0)
        e = errno;
    if (e) {
        unlink(out->tmp);
        out->tmp[0] = '\0';
        return lava_fail(err, n, "cannot write %s: %s", out->path, strerror(e));
    }
    out->tmp[0] = '\0';
    return 0;
}

void lava_file_out_abandon(lava_file_out *out)
{
    if (out->f)
        fclose(out->f);
    out->f = NULL;
    if (out->tmp[0])
        unlink(out->tmp);
    out->tmp[0] = '\0';
}

int lava_file_out_check(const char *path, char *err, size_t n)
{
    char target[4096];
    int exists;
    mode_t mode;
    if (resolve_target(path, target, sizeof target, &exists, &mode, err, n) != 0)
        return -1;
    char dir[4096];
    dir_of(target, dir, sizeof dir);
    if (access(dir, W_OK | X_OK) != 0)
        return explain_dir(path, errno, err, n);
    return 0;
}

FILE *lava_file_open_log(const char *path, char *err, size_t n)
{
    char target[4096];
    int exists;
    mode_t mode;
    if (resolve_target(path, target, sizeof target, &exists, &mode, err, n) != 0)
        return NULL;
    /* Checked again on the open file: what was looked at may have been swapped since. */
    int fd = open(target, O_WRONLY | O_CREAT | O_NONBLOCK | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY,
                  0666);
    if (fd < 0) {
        int e = errno;
        if (e == ENOENT || e == EACCES || e == EROFS)
            explain_dir(path, e, err, n);
        else
            lava_fail(err, n, "cannot write %s: %s", path, strerror(e));
        return NULL;
    }
    struct stat st;
    if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        close(fd);
        lava_fail(err, n, "cannot write %s: not a regular file", path);
        return NULL;
    }
    if (fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK) != 0 || ftruncate(fd, 0) != 0) {
        int e = errno;
        close(fd);
        lava_fail(err, n, "cannot write %s: %s", path, strerror(e));
        return NULL;
    }
    FILE *f = fdopen(fd, "w");
    if (!f) {
        int e = errno;
        close(fd);
        lava_fail(err, n, "cannot write %s: %s", path, strerror(e));
    }
    return f;
}

int lava_file_same(const char *a, const char *b)
{
    struct stat sa, sb;
    return a && b && stat(a, &sa) == 0 && stat(b, &sb) == 0 && sa.st_dev == sb.st_dev &&
           sa.st_ino == sb.st_ino;
}
