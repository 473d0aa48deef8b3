#include "text.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#if defined(_WIN32)
#include <fcntl.h>
#include <io.h>
#include <limits.h>
#else
#include <fcntl.h>
#include <unistd.h>
#endif

#include "error.h"

/* ---- reading a whole file ------------------------------------------------------------------
 * The file is checked before a byte is read: only a regular file is read (a FIFO or a device
 * such as /dev/zero never ends, a directory has no text), and one larger than the limit is
 * refused from its size. It is then read into one buffer of that size, and on to its end in
 * case it grew meanwhile, still within the limit. */

#if defined(_WIN32)
typedef struct _stat64 file_stat;
#define stat_path _stat64
#define stat_fd _fstat64
#define OPEN_FLAGS (_O_RDONLY | _O_BINARY)
#define open_file _open
#define close_file _close
#ifndef S_ISREG
#define S_ISREG(m) (((m) & _S_IFMT) == _S_IFREG)
#endif
#ifndef S_ISDIR
#define S_ISDIR(m) (((m) & _S_IFMT) == _S_IFDIR)
#endif
static long long read_some(int fd, char *buf, size_t n)
{
    return _read(fd, buf, n > INT_MAX ? INT_MAX : (unsigned)n);
}
#else
typedef struct stat file_stat;
#define stat_path stat
#define stat_fd fstat
/* O_NONBLOCK: should the path become a FIFO between the check and the open, opening it does
 * not wait for a writer (reads of a regular file ignore the flag). */
#define OPEN_FLAGS (O_RDONLY | O_NONBLOCK | O_NOCTTY)
#define open_file open
#define close_file close
static long long read_some(int fd, char *buf, size_t n)
{
    return (long long)read(fd, buf, n > 1u << 30 ? 1u << 30 : n);
}
#endif

/* What a path that is not a regular file is, for messages. */
static const char *kind_of(const file_stat *st)
{
    if (S_ISDIR(st->st_mode))
        return "is a directory";
#if defined(S_ISFIFO)
    if (S_ISFIFO(st->st_mode))
        return "not a regular file (a FIFO)";
#endif
#if defined(S_ISSOCK)
    if (S_ISSOCK(st->st_mode))
        return "not a regular file (a socket)";
#endif
#if defined(S_ISCHR) && defined(S_ISBLK)
    if (S_ISCHR(st->st_mode) || S_ISBLK(st->st_mode))
        return "not a regular file (a device)";
#endif
    return "not a regular file";
}

static fm_result too_large(fm_error *err, const char *path, unsigned long long size, int at_least,
                           uint64_t limit, const char *setting)
{
    return fm__fail(err, FM_ERR_TOO_LARGE,
                    "%s: %s%llu bytes, larger than the limit of %llu bytes%s", path,
                    at_least ? "at least " : "", size, (unsigned long long)limit, setting);
}

/* Reads fd (a regular file of `expected` bytes, within limit) to its end. */
static fm_result read_all(const fm_allocator *a, int fd, const char *path, size_t expected,
                          size_t limit, const char *setting, char **out, size_t *out_size,
                          fm_error *err)
{
    /* One byte more than expected: the terminator, and room to see that the file grew. */
    size_t cap = expected + 1, len = 0;
    char *buf = fm__alloc(a, cap);
    if (!buf)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading %llu bytes", path,
                        (unsigned long long)expected);
    fm_result r = FM_OK;
    char reason[128];
    for (;;) {
        if (len == cap) { /* it grew: more room, as far as the limit allows */
            if (len > limit) {
                r = too_large(err, path, len, 1, limit, setting);
                break;
            }
            size_t ncap = cap <= limit / 2 ? cap * 2 : limit + 1;
            if (ncap < 65536) /* files that give no size, such as those of /proc */
                ncap = limit < 65536 ? limit + 1 : 65536;
            char *nbuf = fm__alloc(a, ncap);
            if (!nbuf) {
                r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading the file", path);
                break;
            }
            memcpy(nbuf, buf, len);
            fm__free(a, buf, cap);
            buf = nbuf;
            cap = ncap;
        }
        long long got = read_some(fd, buf + len, cap - len);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0) {
            r = fm__fail(err, FM_ERR_IO, "%s: read error: %s", path,
                         fm__errno_text(errno, reason, sizeof reason));
            break;
        }
        if (got == 0)
            break;
        len += (size_t)got;
    }
    if (r == FM_OK && len > limit)
        r = too_large(err, path, len, 1, limit, setting);
    if (r == FM_OK && len + 1 != cap) {
        /* It shrank or grew while read: the caller frees with size + 1, so fit it exactly. */
        char *exact = fm__alloc(a, len + 1);
        if (!exact)
            r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading the file", path);
        else
            memcpy(exact, buf, len);
        fm__free(a, buf, cap);
        buf = exact;
        cap = len + 1;
    }
    if (r != FM_OK) {
        fm__free(a, buf, cap);
        return r;
    }
    buf[len] = '\0';
    *out = buf;
    *out_size = len;
    return FM_OK;
}

static fm_result read_file(const fm_allocator *a, const char *path, uint64_t max_bytes,
                           const char *setting, char **out, size_t *out_size, fm_error *err)
{
    *out = NULL;
    *out_size = 0;
    /* The buffer holds the text and its terminator. */
    size_t limit = max_bytes ? (max_bytes < SIZE_MAX ? (size_t)max_bytes : SIZE_MAX - 1)
                             : (size_t)FM_TEXT_FILE_BYTES_DEFAULT;
    char reason[128];
    file_stat st;
    /* Checked before the open, which could block (a FIFO) or have effects (a device). */
    if (stat_path(path, &st) != 0)
        return fm__fail(err, FM_ERR_IO, "%s: cannot open: %s", path,
                        fm__errno_text(errno, reason, sizeof reason));
    if (!S_ISREG(st.st_mode))
        return fm__fail(err, FM_ERR_IO, "%s: %s", path, kind_of(&st));
    int fd = open_file(path, OPEN_FLAGS);
    if (fd < 0)
        return fm__fail(err, FM_ERR_IO, "%s: cannot open: %s", path,
                        fm__errno_text(errno, reason, sizeof reason));
    fm_result r = FM_OK;
    /* Again on what was opened: the path may have changed since. */
    if (stat_fd(fd, &st) != 0)
        r = fm__fail(err, FM_ERR_IO, "%s: cannot read its size: %s", path,
                     fm__errno_text(errno, reason, sizeof reason));
    else if (!S_ISREG(st.st_mode))
        r = fm__fail(err, FM_ERR_IO, "%s: %s", path, kind_of(&st));
    else if (st.st_size < 0 || (unsigned long long)st.st_size > limit)
        r = too_large(err, path, (unsigned long long)st.st_size, 0, limit, setting);
    else
        r = read_all(a, fd, path, (size_t)st.st_size, limit, setting, out, out_size, err);
    close_file(fd);
    return r;
}

fm_result fm__text_read_file(const fm_allocator *a, const char *path, char **out, size_t *out_size,
                             fm_error *err)
{
    return read_file(a, path, 0, "", out, out_size, err);
}

fm_result fm__text_read_file_limited(const fm_allocator *a, const char *path, uint64_t max_bytes,
                                     char **out, size_t *out_size, fm_error *err)
{
    return read_file(a, path, max_bytes, " (max_file_bytes)", out, out_size, err);
}

void fm__text_init(fm__text *t, const char *data, size_t size, const char *name)
{
    t->data = data;
    t->size = size;
    t->pos = 0;
    t->line_start = 0;
    t->line = 1;
    t->name = name ? name : "<memory>";
    t->point_state = 0;
}

void fm__text_span(const fm__text *t, size_t begin, size_t end, fm__text *span)
{
    fm__text_init(span, t->data + begin, end - begin, t->name);
    span->point_state = t->point_state;
    memcpy(span->point, t->point, sizeof span->point);
}

void fm__text_span_done(fm__text *t, const fm__text *span)
{
    t->point_state = span->point_state;
    memcpy(t->point, span->point, sizeof t->point);
}

uint32_t fm__text_column(const fm__text *t) { return (uint32_t)(t->pos - t->line_start + 1); }

static int is_blank(char c) { return c == ' ' || c == '\t' || c == '\v' || c == '\f'; }
static int is_eol(char c) { return c == '\n' || c == '\r'; }

void fm__text_skip_blanks(fm__text *t)
{
    while (t->pos < t->size && is_blank(t->data[t->pos]))
        t->pos++;
}

int fm__text_at_end(const fm__text *t) { return t->pos >= t->size; }

int fm__text_at_eol(const fm__text *t) { return t->pos >= t->size || is_eol(t->data[t->pos]); }

void fm__text_next_line(fm__text *t)
{
    while (t->pos < t->size && !is_eol(t->data[t->pos]))
        t->pos++;
    if (t->pos < t->size) {
        if (t->data[t->pos] == '\r' && t->pos + 1 < t->size && t->data[t->pos + 1] == '\n')
            t->pos++;
        t->pos++;
        t->line++;
        t->line_start = t->pos;
    }
}

size_t fm__text_token(fm__text *t, const char **out_start)
{
    fm__text_skip_blanks(t);
    size_t start = t->pos;
    while (t->pos < t->size && !is_blank(t->data[t->pos]) && !is_eol(t->data[t->pos]))
        t->pos++;
    *out_start = t->data + start;
    return t->pos - start;
}

static int is_digit(char c) { return c >= '0' && c <= '9'; }

/* Length of a well-formed number at p (at most n bytes), or 0. */
static size_t number_length(const char *p, size_t n, int allow_fraction)
{
    size_t k = 0, digits = 0;
    if (k < n && (p[k] == '+' || p[k] == '-'))
        k++;
    while (k < n && is_digit(p[k]))
        k++, digits++;
    if (allow_fraction && k < n && p[k] == '.') {
        k++;
        while (k < n && is_digit(p[k]))
            k++, digits++;
    }
    if (digits == 0)
        return 0;
    if (allow_fraction && k < n && (p[k] == 'e' || p[k] == 'E')) {
        size_t e = k + 1, edigits = 0;
        if (e < n && (p[e] == '+' || p[e] == '-'))
            e++;
        while (e < n && is_digit(p[e]))
            e++, edigits++;
        if (edigits == 0)
            return 0;
        k = e;
    }
    /* The number must end at a blank, a line end, the end, or a '/' (OBJ face corners). */
    if (k < n && !is_blank(p[k]) && !is_eol(p[k]) && p[k] != '/')
        return 0;
    return k;
}

int fm__text_is_decimal(const char *s, size_t n) { return n > 0 && number_length(s, n, 1) == n; }

/* Compares n bytes with a lower-case word, ignoring ASCII case. */
static int lower_equal(const char *s, size_t n, const char *word)
{
    if (strlen(word) != n)
        return 0;
    for (size_t k = 0; k < n; k++) {
        char c = s[k] >= 'A' && s[k] <= 'Z' ? (char)(s[k] - 'A' + 'a') : s[k];
        if (c != word[k])
            return 0;
    }
    return 1;
}

int fm__text_is_non_finite_word(const char *s, size_t n)
{
    if (n > 0 && (s[0] == '+' || s[0] == '-'))
        s++, n--;
    if (n >= 5 && lower_equal(s, 4, "nan(") && s[n - 1] == ')')
        return 1;
    return lower_equal(s, n, "nan") || lower_equal(s, n, "inf") || lower_equal(s, n, "infinity");
}

/* The C library's number functions follow the locale's decimal point, which may be ',' or
 * even several bytes; the texts we read and write always use '.'. locale_point finds the
 * current thread's decimal point by formatting 0.5, which, unlike localeconv(), is thread-safe
 * and honours a per-thread locale. NULL means '.'. */
static const char *locale_point(char buf[16])
{
    char half[24];
    int n = snprintf(half, sizeof half, "%.1f", 0.5);
    /* "0<point>5" */
    if (n < 3 || n > 15 || half[0] != '0' || half[n - 1] != '5')
        return NULL;
    memcpy(buf, half + 1, (size_t)(n - 2));
    buf[n - 2] = '\0';
    return strcmp(buf, ".") != 0 ? buf : NULL;
}

/* The number at the cursor (after blanks) copied into buf with the locale's decimal point, so
 * that strtof or strtod can read it; its length in the text, or 0 when there is none. */
static size_t localised_number(fm__text *t, char *buf, size_t buf_size)
{
    fm__text_skip_blanks(t);
    const char *p = t->data + t->pos;
    size_t len = number_length(p, t->size - t->pos, 1);
    if (len == 0 || len > FM_TEXT_NUMBER_MAX || buf_size < FM_TEXT_NUMBER_MAX * 8 + 1)
        return 0;
    if (t->point_state == 0) {
        char point_buf[16];
        const char *found = locale_point(point_buf);
        t->point_state = 1;
        if (found && strlen(found) < sizeof t->point) {
            memcpy(t->point, found, strlen(found) + 1);
            t->point_state = 2;
        }
    }
    const char *point = t->point_state == 2 ? t->point : NULL;
    size_t point_len = point ? strlen(point) : 1, n = 0;
    if (point_len > 8)
        return 0;
    for (size_t k = 0; k < len; k++) {
        if (p[k] == '.' && point) {
            memcpy(buf + n, point, point_len);
            n += point_len;
        } else {
            buf[n++] = p[k];
        }
    }
    buf[n] = '\0';
    return len;
}

int fm__text_float(fm__text *t, float *out)
{
    char buf[FM_TEXT_NUMBER_MAX * 8 + 1];
    size_t len = localised_number(t, buf, sizeof buf);
    if (len == 0)
        return 0;
    char *end;
    float v = strtof(buf, &end);
    if (*end != '\0' || !isfinite(v))
        return 0;
    *out = v;
    t->pos += len;
    return 1;
}

int fm__text_double(fm__text *t, double *out)
{
    char buf[FM_TEXT_NUMBER_MAX * 8 + 1];
    size_t len = localised_number(t, buf, sizeof buf);
    if (len == 0)
        return 0;
    char *end;
    double v = strtod(buf, &end);
    if (*end != '\0' || !isfinite(v))
        return 0;
    *out = v;
    t->pos += len;
    return 1;
}

int fm__text_int(fm__text *t, long long *out)
{
    fm__text_skip_blanks(t);
    const char *p = t->data + t->pos;
    size_t len = number_length(p, t->size - t->pos, 0);
    if (len == 0)
        return 0;
    size_t k = 0;
    int negative = 0;
    if (p[k] == '+' || p[k] == '-')
        negative = p[k++] == '-';
    /* The magnitude, unsigned, refused as soon as it would pass what int64 holds. */
    uint64_t limit = negative ? (uint64_t)INT64_MAX + 1u : (uint64_t)INT64_MAX, v = 0;
    for (; k < len; k++) {
        uint64_t digit = (uint64_t)(p[k] - '0');
        if (v > (limit - digit) / 10u)
            return 0;
        v = v * 10u + digit;
    }
    *out = negative && v > 0 ? -(long long)(v - 1u) - 1 : (long long)v;
    t->pos += len;
    return 1;
}

int fm__format_float(char *buf, size_t size, float value)
{
    char tmp[64];
    int n = snprintf(tmp, sizeof tmp, "%.9g", (double)value);
    if (n < 0 || (size_t)n >= sizeof tmp)
        return snprintf(buf, size, "%s", "nan"); /* cannot happen for a float */
    char point_buf[16];
    const char *point = locale_point(point_buf);
    char *at = point ? strstr(tmp, point) : NULL;
    if (at) {
        size_t point_len = strlen(point);
        *at = '.';
        memmove(at + 1, at + point_len, strlen(at + point_len) + 1);
    }
    return snprintf(buf, size, "%s", tmp);
}
