#include "save_file.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#if !defined(_WIN32)
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#endif

#include "error.h"
#include "text.h"

void fm__out_init(fm__out *o, fm_write_fn write, void *user)
{
    o->write = write;
    o->user = user;
    o->used = 0;
    o->failed = 0;
}

void fm__out_flush(fm__out *o)
{
    if (!o->failed && o->used > 0 && o->write(o->user, o->buf, o->used) != 0)
        o->failed = 1;
    o->used = 0;
}

void fm__out_text(fm__out *o, const char *s)
{
    for (; *s; s++)
        fm__out_char(o, *s);
}

void fm__out_float(fm__out *o, float value)
{
    if (FM_OUT_SIZE - o->used < FM_OUT_PIECE)
        fm__out_flush(o);
    int n = fm__format_float(o->buf + o->used, FM_OUT_SIZE - o->used, value);
    if (n > 0)
        o->used += (size_t)n;
}

void fm__out_uint(fm__out *o, uint64_t value)
{
    char digits[24];
    size_t n = 0;
    do {
        digits[n++] = (char)('0' + value % 10);
        value /= 10;
    } while (value);
    if (FM_OUT_SIZE - o->used < FM_OUT_PIECE)
        fm__out_flush(o);
    while (n > 0)
        o->buf[o->used++] = digits[--n];
}

#if !defined(_WIN32)
enum { MAX_LINK_HOPS = 40 }; /* Linux's own limit on following links */

/* Follows the symbolic links of s->path into s->target, the file the save replaces or makes
 * (a dangling link names the file to make). *exists says whether it exists, and *st is its
 * lstat then. 0, or the errno value that stopped it. */
static int find_target(fm__save *s, struct stat *st, int *exists)
{
    char *t = s->target;
    char *link = s->temp; /* scratch until the temporary name is made */
    size_t n = strlen(s->path);
    if (n == 0)
        return ENOENT;
    if (n >= FM_SAVE_PATH_SIZE)
        return ENAMETOOLONG;
    memcpy(t, s->path, n + 1);
    for (int hops = 0;; hops++) {
        if (lstat(t, st) != 0) {
            if (errno != ENOENT)
                return errno;
            *exists = 0; /* a new file, or a missing folder that creating it will report */
            return 0;
        }
        if (!S_ISLNK(st->st_mode)) {
            *exists = 1;
            return 0;
        }
        if (hops == MAX_LINK_HOPS)
            return ELOOP;
        ssize_t got = readlink(t, link, FM_SAVE_PATH_SIZE);
        if (got < 0)
            return errno;
        if (got == 0)
            return ENOENT;
        if ((size_t)got >= FM_SAVE_PATH_SIZE)
            return ENAMETOOLONG;
        link[got] = '\0';
        /* A relative link is relative to the folder that holds it. */
        size_t keep = 0;
        if (link[0] != '/') {
            const char *slash = strrchr(t, '/');
            keep = slash ? (size_t)(slash - t) + 1 : 0;
        }
        if (keep + (size_t)got >= FM_SAVE_PATH_SIZE)
            return ENAMETOOLONG;
        memcpy(t + keep, link, (size_t)got + 1);
    }
}

static uint64_t mix64(uint64_t x)
{
    x += 0x9E3779B97F4A7C15u;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9u;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBu;
    return x ^ (x >> 31);
}

/* Creates s->temp, "target.XXXXXX" with random X's, as fopen would create a file (mode 0666
 * less the umask and the folder's default ACL; mkstemp would make it 0600). A descriptor, or
 * -1 with errno set. */
static int create_temp(fm__save *s)
{
    static const char digits[] = "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789";
    size_t n = strlen(s->target);
    if (n + 8 > FM_SAVE_PATH_SIZE) {
        errno = ENAMETOOLONG;
        return -1;
    }
    memcpy(s->temp, s->target, n);
    s->temp[n] = '.';
    s->temp[n + 7] = '\0';
    /* Names only need to differ between concurrent saves; O_EXCL settles any collision. */
    uint64_t seed = (uint64_t)(uintptr_t)s ^ ((uint64_t)time(NULL) << 24) ^
                    ((uint64_t)getpid() << 44) ^ (uint64_t)clock();
    for (uint64_t attempt = 0; attempt < 100; attempt++) {
        uint64_t x = mix64(seed + attempt);
        for (size_t k = 1; k <= 6; k++, x /= 62)
            s->temp[n + k] = digits[x % 62];
        int fd = open(s->temp, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (fd >= 0 || errno != EEXIST)
            return fd;
    }
    errno = EEXIST;
    return -1;
}

/* Opens a device or a pipe to write in place. A pipe with no reader fails with ENXIO instead
 * of waiting for one. A stream, or NULL with errno set. */
static FILE *open_in_place(const char *target)
{
    int fd = open(target, O_WRONLY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0)
        return NULL;
    int flags = fcntl(fd, F_GETFL);
    FILE *f = NULL;
    if (flags != -1 && fcntl(fd, F_SETFL, flags & ~O_NONBLOCK) != -1)
        f = fdopen(fd, "wb");
    if (!f) {
        int e = errno;
        close(fd);
        errno = e;
    }
    return f;
}

/* Opens where the text goes: s->temp (set), or the target itself for a device or a pipe.
 * *context says what failed when it is not plain. 0, or an errno value. */
static int open_target(fm__save *s, const char **context)
{
    struct stat st;
    int exists = 0;
    int e = find_target(s, &st, &exists);
    s->temp[0] = '\0';
    if (e) {
        *context = "following its symbolic links: ";
        return e;
    }
    if (exists && S_ISDIR(st.st_mode))
        return EISDIR;
    if (exists && !S_ISREG(st.st_mode)) {
        s->file = open_in_place(s->target);
        return s->file ? 0 : errno;
    }
    int fd = create_temp(s);
    if (fd < 0) {
        e = errno;
        s->temp[0] = '\0';
        if (e == ENAMETOOLONG)
            *context = "no room for a temporary name beside it: ";
        else if (e != ENOENT)
            *context = "cannot create a temporary file beside it: ";
        return e;
    }
    /* Keep the owner where we may (root, or a file of ours), then the permission bits. */
    if (exists && fchown(fd, st.st_uid, st.st_gid) != 0)
        errno = 0; /* not ours to give: the new file is the saver's */
    if (!exists || fchmod(fd, st.st_mode & 07777) == 0)
        s->file = fdopen(fd, "wb");
    if (!s->file) {
        e = errno;
        close(fd);
        unlink(s->temp);
        s->temp[0] = '\0';
        return e;
    }
    return 0;
}

/* Syncs the folder holding s->target, so that the rename survives a crash. Best effort: some
 * file systems cannot, and the new file is in place either way. Uses s->temp. */
static void sync_folder(fm__save *s)
{
    const char *slash = strrchr(s->target, '/');
    size_t n = slash ? (size_t)(slash - s->target) : 1;
    if (slash == s->target)
        n = 1; /* the root */
    memcpy(s->temp, slash ? s->target : ".", n);
    s->temp[n] = '\0';
    int fd = open(s->temp, O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        if (fsync(fd) != 0)
            errno = 0;
        close(fd);
    }
    s->temp[0] = '\0';
}
#endif

/* A path as messages show it: its last SHOWN_PATH bytes after "...", when it is longer, so the
 * reason still fits in the message. */
enum { SHOWN_PATH = 240 };

static const char *shown_path(const char *path, const char **ellipsis)
{
    size_t n = strlen(path);
    *ellipsis = n > SHOWN_PATH ? "..." : "";
    return n > SHOWN_PATH ? path + n - SHOWN_PATH : path;
}

fm_result fm__save_begin(fm__save *s, const char *path, fm_error *err)
{
    s->path = path;
    s->file = NULL;
    s->error = 0;
    s->temp[0] = '\0';
    const char *context = "";
#if defined(_WIN32)
    /* No replacing rename here: written in place. */
    snprintf(s->target, sizeof s->target, "%s", path);
    s->file = fopen(path, "wb");
    int e = s->file ? 0 : errno;
#else
    int e = open_target(s, &context);
#endif
    if (e) {
        char reason[128];
        const char *ellipsis, *shown = shown_path(path, &ellipsis);
        return fm__fail(err, FM_ERR_IO, "%s%s: cannot open for writing: %s%s", ellipsis, shown,
                        context, fm__errno_text(e, reason, sizeof reason));
    }
    return FM_OK;
}

int32_t fm__save_write(void *user, const void *data, size_t size)
{
    fm__save *s = user;
    errno = 0;
    if (fwrite(data, 1, size, s->file) == size)
        return 0;
    s->error = errno ? errno : EIO;
    return 1;
}

fm_result fm__save_end(fm__save *s, int failed, fm_error *err)
{
    const char *what = "write failed";
    int e = 0;
    errno = 0;
    if (!failed && fflush(s->file) != 0)
        e = errno ? errno : EIO;
#if !defined(_WIN32)
    /* The content reaches the disk before the name does, or a crash could leave it empty. */
    if (!failed && !e && s->temp[0] && fsync(fileno(s->file)) != 0)
        e = errno;
#endif
    errno = 0;
    if (fclose(s->file) != 0 && !failed && !e)
        e = errno ? errno : EIO;
    s->file = NULL;
    if (!failed && !e && s->temp[0]) {
        if (rename(s->temp, s->target) != 0) {
            e = errno;
            what = "cannot replace it";
        } else {
            s->temp[0] = '\0';
#if !defined(_WIN32)
            sync_folder(s);
#endif
        }
    }
    if (!failed && !e) {
        fm__ok(err);
        return FM_OK;
    }
    if (failed)
        e = s->error;
    if (s->temp[0])
        remove(s->temp);
    s->temp[0] = '\0';
    char reason[128];
    const char *ellipsis, *shown = shown_path(s->path, &ellipsis);
    return fm__fail(err, FM_ERR_IO, "%s%s: %s: %s", ellipsis, shown, what,
                    e ? fm__errno_text(e, reason, sizeof reason) : "unknown error");
}
