#include "save_file.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#if !defined(_WIN32)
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

/* Opens where the text goes, setting s->temp when it is a temporary file. */
static FILE *open_target(fm__save *s)
{
    char *temp = s->temp;
    size_t temp_size = sizeof s->temp;
    const char *path = s->path;
    temp[0] = '\0';
#if defined(_WIN32)
    (void)temp_size;
    return fopen(path, "wb");
#else
    struct stat st;
    int exists = lstat(path, &st) == 0;
    if (exists && !S_ISREG(st.st_mode)) /* a device, pipe or symbolic link: write through it */
        return fopen(path, "wb");
    if ((size_t)snprintf(temp, temp_size, "%s.XXXXXX", path) >= temp_size) {
        temp[0] = '\0';
        return fopen(path, "wb");
    }
    int fd = mkstemp(temp);
    if (fd < 0) { /* e.g. a folder we may not create files in, holding a file we may write */
        temp[0] = '\0';
        return fopen(path, "wb");
    }
    /* mkstemp makes the file private; give it the old file's mode, or the usual one. */
    FILE *f = fchmod(fd, exists ? (st.st_mode & 0777) : 0644) == 0 ? fdopen(fd, "wb") : NULL;
    if (!f) {
        close(fd);
        remove(temp);
        temp[0] = '\0';
    }
    return f;
#endif
}

fm_result fm__save_begin(fm__save *s, const char *path, fm_error *err)
{
    s->path = path;
    s->error = 0;
    s->file = open_target(s);
    if (!s->file) {
        char reason[128];
        return fm__fail(err, FM_ERR_IO, "%s: cannot open for writing: %s", path,
                        fm__errno_text(errno, reason, sizeof reason));
    }
    return FM_OK;
}

int32_t fm__save_write(void *user, const void *data, size_t size)
{
    fm__save *s = user;
    errno = 0;
    if (fwrite(data, 1, size, s->file) == size)
        return 0;
    s->error = errno;
    return 1;
}

fm_result fm__save_end(fm__save *s, int failed, fm_error *err)
{
    errno = 0;
    int closed = fclose(s->file);
    s->file = NULL;
    if (!failed && closed != 0)
        s->error = errno;
    if (!failed && closed == 0 && s->temp[0] && rename(s->temp, s->path) != 0) {
        s->error = errno;
        closed = -1;
    }
    if (!failed && closed == 0) {
        fm__ok(err);
        return FM_OK;
    }
    if (s->temp[0])
        remove(s->temp);
    char reason[128];
    return fm__fail(err, FM_ERR_IO, "%s: write failed: %s", s->path,
                    s->error ? fm__errno_text(s->error, reason, sizeof reason) : "unknown error");
}
