#include "text.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "error.h"

fm_result fm__text_read_file(const fm_allocator *a, const char *path, char **out, size_t *out_size,
                             fm_error *err)
{
    *out = NULL;
    *out_size = 0;
    FILE *f = fopen(path, "rb");
    char reason[128];
    if (!f)
        return fm__fail(err, FM_ERR_IO, "%s: cannot open: %s", path,
                        fm__errno_text(errno, reason, sizeof reason));
    size_t cap = 0, len = 0;
    char *buf = NULL;
    fm_result r = FM_OK;
    for (;;) {
        if (len + 1 >= cap) {
            size_t ncap = cap ? cap * 2 : 65536;
            if (ncap < cap) {
                r = fm__fail(err, FM_ERR_TOO_LARGE, "%s: file too large", path);
                break;
            }
            char *nbuf = fm__alloc(a, ncap);
            if (!nbuf) {
                r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading the file", path);
                break;
            }
            if (buf)
                memcpy(nbuf, buf, len);
            fm__free(a, buf, cap);
            buf = nbuf;
            cap = ncap;
        }
        size_t got = fread(buf + len, 1, cap - 1 - len, f);
        len += got;
        if (got == 0) {
            if (ferror(f))
                r = fm__fail(err, FM_ERR_IO, "%s: read error", path);
            break;
        }
    }
    fclose(f);
    if (r != FM_OK) {
        fm__free(a, buf, cap);
        return r;
    }
    /* Shrink to exactly len + 1 so the caller can free with the size it knows. */
    char *exact = fm__alloc(a, len + 1);
    if (!exact) {
        fm__free(a, buf, cap);
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory reading the file", path);
    }
    memcpy(exact, buf, len);
    exact[len] = '\0';
    fm__free(a, buf, cap);
    *out = exact;
    *out_size = len;
    return FM_OK;
}

void fm__text_init(fm__text *t, const char *data, size_t size, const char *name)
{
    t->data = data;
    t->size = size;
    t->pos = 0;
    t->line_start = 0;
    t->line = 1;
    t->name = name ? name : "<memory>";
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
    char point_buf[16];
    const char *point = locale_point(point_buf);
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

void fm__text_describe(const fm__text *t, char *buf, size_t size)
{
    fm__text c = *t;
    fm__text_skip_blanks(&c);
    if (fm__text_at_end(&c)) {
        snprintf(buf, size, "end of file");
        return;
    }
    if (fm__text_at_eol(&c)) {
        snprintf(buf, size, "end of line");
        return;
    }
    const char *start;
    size_t len = fm__text_token(&c, &start);
    /* Copied byte by byte: a NUL or any byte that is not printable ASCII is shown as '?', so
     * messages stay plain text and show the whole token. */
    char shown[32];
    size_t k = 0;
    for (; k < len && k < 24; k++)
        shown[k] =
            (unsigned char)start[k] < 0x20 || (unsigned char)start[k] > 0x7e ? '?' : start[k];
    shown[k] = '\0';
    snprintf(buf, size, "\"%s%s\"", shown, len > 24 ? "..." : "");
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
