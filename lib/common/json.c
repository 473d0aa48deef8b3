/* The small JSON reader of json.h (RFC 8259 values; only what a reader asks for is decoded). */
#include <stdio.h>
#include <string.h>

#include "error.h"
#include "json.h"
#include "utf8.h"

static int at_end(const fm__text *t) { return t->pos >= t->size; }

static char peek(const fm__text *t) { return at_end(t) ? '\0' : t->data[t->pos]; }

/* RFC 8259's white space: space, tab, line feed and carriage return (not \v or \f). */
void fm__json_space(fm__text *t)
{
    while (!at_end(t)) {
        char c = peek(t);
        if (c == ' ' || c == '\t')
            t->pos++;
        else if (c == '\n' || c == '\r')
            fm__text_next_line(t);
        else
            return;
    }
}

int fm__json_eat(fm__text *t, char c)
{
    fm__json_space(t);
    if (peek(t) != c)
        return 0;
    t->pos++;
    return 1;
}

fm_result fm__json_expected(const fm__text *t, const char *what, fm_error *err)
{
    char found[64];
    if (at_end(t))
        snprintf(found, sizeof found, "end of file");
    else if ((unsigned char)peek(t) < 0x20 || (unsigned char)peek(t) >= 0x7f)
        snprintf(found, sizeof found, "byte 0x%02x", (unsigned)(unsigned char)peek(t));
    else
        snprintf(found, sizeof found, "'%c'", peek(t));
    return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, fm__text_column(t),
                       "expected %s, found %s", what, found);
}

/* fm__json_expected at byte `pos` of the cursor's line. */
static fm_result expected_at(const fm__text *t, size_t pos, const char *what, fm_error *err)
{
    fm__text at = *t;
    at.pos = pos;
    return fm__json_expected(&at, what, err);
}

static int hex_value(char c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    if (c >= 'a' && c <= 'f')
        return c - 'a' + 10;
    if (c >= 'A' && c <= 'F')
        return c - 'A' + 10;
    return -1;
}

/* Appends code point cp as UTF-8; 0 when it does not fit. buf NULL only counts. */
static int put_utf8(char *buf, size_t size, size_t *n, unsigned long cp)
{
    unsigned char b[4];
    size_t len;
    if (cp < 0x80) {
        b[0] = (unsigned char)cp;
        len = 1;
    } else if (cp < 0x800) {
        b[0] = (unsigned char)(0xc0 | (cp >> 6));
        b[1] = (unsigned char)(0x80 | (cp & 0x3f));
        len = 2;
    } else if (cp < 0x10000) {
        b[0] = (unsigned char)(0xe0 | (cp >> 12));
        b[1] = (unsigned char)(0x80 | ((cp >> 6) & 0x3f));
        b[2] = (unsigned char)(0x80 | (cp & 0x3f));
        len = 3;
    } else {
        b[0] = (unsigned char)(0xf0 | (cp >> 18));
        b[1] = (unsigned char)(0x80 | ((cp >> 12) & 0x3f));
        b[2] = (unsigned char)(0x80 | ((cp >> 6) & 0x3f));
        b[3] = (unsigned char)(0x80 | (cp & 0x3f));
        len = 4;
    }
    if (buf) {
        if (*n + len >= size)
            return 0;
        memcpy(buf + *n, b, len);
    }
    *n += len;
    return 1;
}

static int put_byte(char *buf, size_t size, size_t *n, char c)
{
    if (buf) {
        if (*n + 1 >= size)
            return 0;
        buf[*n] = c;
    }
    ++*n;
    return 1;
}

/* Four hex digits after "\u". */
static int read_hex4(fm__text *t, unsigned long *out)
{
    if (t->size - t->pos < 4)
        return 0;
    unsigned long v = 0;
    for (int i = 0; i < 4; i++) {
        int h = hex_value(t->data[t->pos + (size_t)i]);
        if (h < 0)
            return 0;
        v = v * 16 + (unsigned long)h;
    }
    t->pos += 4;
    *out = v;
    return 1;
}

fm_result fm__json_string(fm__text *t, char *buf, size_t size, fm_error *err)
{
    fm__json_space(t);
    if (peek(t) != '"')
        return fm__json_expected(t, "a string", err);
    t->pos++;
    size_t n = 0;
    for (;;) {
        if (at_end(t) || fm__text_at_eol(t))
            return fm__json_expected(t, "the end of the string ('\"')", err);
        unsigned char c = (unsigned char)t->data[t->pos];
        if (c == '"') {
            t->pos++;
            break;
        }
        if (c < 0x20)
            return fm__json_expected(t, "a string character (control bytes must be escaped)", err);
        if (c >= 0x80) {
            /* Checked in skipped strings too: the text rule holds for the whole file. */
            size_t len = fm__utf8_char(t->data + t->pos, t->size - t->pos);
            if (len == 0)
                return fm__utf8_fail(t, t->pos, err);
            for (size_t k = 0; k < len; k++)
                if (!put_byte(buf, size, &n, t->data[t->pos + k]))
                    return fm__json_expected(t, "a shorter string", err);
            t->pos += len;
            continue;
        }
        if (c != '\\') {
            if (!put_byte(buf, size, &n, (char)c))
                return fm__json_expected(t, "a shorter string", err);
            t->pos++;
            continue;
        }
        size_t escape = t->pos; /* errors in an escape point at its backslash */
        t->pos++;
        static const char plain_from[] = "\"\\/bfnrt", plain_to[] = "\"\\/\b\f\n\r\t";
        const char *e = at_end(t) ? NULL : strchr(plain_from, peek(t));
        if (e && *e) {
            if (!put_byte(buf, size, &n, plain_to[e - plain_from]))
                return fm__json_expected(t, "a shorter string", err);
            t->pos++;
            continue;
        }
        if (peek(t) != 'u')
            return expected_at(t, escape, "an escape (\\\" \\\\ \\/ \\b \\f \\n \\r \\t \\uXXXX)",
                               err);
        t->pos++;
        unsigned long cp;
        if (!read_hex4(t, &cp))
            return expected_at(t, escape, "four hex digits after \\u", err);
        /* A lone surrogate is no character: refused as an ill-formed byte is. */
        static const char low_half[] = "the low half of a surrogate pair (not a lone high one)";
        if (cp >= 0xd800 && cp < 0xdc00) {
            unsigned long low;
            if (t->size - t->pos < 2 || t->data[t->pos] != '\\' || t->data[t->pos + 1] != 'u')
                return expected_at(t, escape, low_half, err);
            t->pos += 2;
            if (!read_hex4(t, &low) || low < 0xdc00 || low >= 0xe000)
                return expected_at(t, escape, low_half, err);
            cp = 0x10000 + ((cp - 0xd800) << 10) + (low - 0xdc00);
        } else if (cp >= 0xdc00 && cp < 0xe000) {
            return expected_at(t, escape, "a code point (not a lone low surrogate)", err);
        }
        if (cp == 0)
            return expected_at(t, escape, "a character other than NUL", err);
        if (!put_utf8(buf, size, &n, cp))
            return fm__json_expected(t, "a shorter string", err);
    }
    if (buf)
        buf[n] = '\0';
    return FM_OK;
}

fm_result fm__json_member(fm__text *t, char *buf, size_t size, fm_error *err)
{
    fm__text probe = *t;
    if (fm__json_string(&probe, buf, size, NULL) == FM_OK) {
        *t = probe;
    } else {
        fm_result r = fm__json_string(t, NULL, 0, err); /* reports a malformed name */
        if (r != FM_OK)
            return r;
        buf[0] = '\0';
    }
    if (!fm__json_eat(t, ':'))
        return fm__json_expected(t, "':' after a member name", err);
    return FM_OK;
}

fm_result fm__json_number(fm__text *t, double *out, fm_error *err)
{
    fm__json_space(t);
    /* JSON's grammar is stricter than fm__text_float's: no '+', no leading zeros, digits on
     * both sides of the point. */
    size_t p = t->pos, n = t->size;
    const char *d = t->data;
    size_t q = p;
    if (q < n && d[q] == '-')
        q++;
    if (q >= n || d[q] < '0' || d[q] > '9' ||
        (d[q] == '0' && q + 1 < n && d[q + 1] >= '0' && d[q + 1] <= '9'))
        return fm__json_expected(t, "a number", err);
    while (q < n && d[q] >= '0' && d[q] <= '9')
        q++;
    if (q < n && d[q] == '.') {
        q++;
        if (q >= n || d[q] < '0' || d[q] > '9')
            return fm__json_expected(t, "a number (digits after '.')", err);
        while (q < n && d[q] >= '0' && d[q] <= '9')
            q++;
    }
    if (q < n && (d[q] == 'e' || d[q] == 'E')) {
        q++;
        if (q < n && (d[q] == '+' || d[q] == '-'))
            q++;
        if (q >= n || d[q] < '0' || d[q] > '9')
            return fm__json_expected(t, "a number (digits in the exponent)", err);
        while (q < n && d[q] >= '0' && d[q] <= '9')
            q++;
    }
    /* The span alone, so that the text reader sees the number end where JSON's does. */
    fm__text span;
    fm__text_span(t, p, q, &span);
    double v;
    int ok = fm__text_double(&span, &v);
    fm__text_span_done(t, &span);
    if (!ok)
        return fm__json_expected(t, "a finite number", err);
    t->pos = q;
    *out = v;
    return FM_OK;
}

static fm_result skip_literal(fm__text *t, const char *word, fm_error *err)
{
    size_t n = strlen(word);
    if (t->size - t->pos < n || memcmp(t->data + t->pos, word, n) != 0)
        return fm__json_expected(t, "a value", err);
    t->pos += n;
    return FM_OK;
}

fm_result fm__json_skip(fm__text *t, int depth, fm_error *err)
{
    fm__json_space(t);
    char c = peek(t);
    double number;
    if (c == '"')
        return fm__json_string(t, NULL, 0, err);
    if (c == '{' || c == '[') {
        if (depth >= FM__JSON_DEPTH_MAX)
            return fm__json_expected(t, "less deeply nested values", err);
        t->pos++;
        char close = c == '{' ? '}' : ']';
        if (fm__json_eat(t, close))
            return FM_OK;
        do {
            if (c == '{') {
                char name[1];
                fm_result r = fm__json_member(t, name, sizeof name, err);
                if (r != FM_OK)
                    return r;
            }
            fm_result r = fm__json_skip(t, depth + 1, err);
            if (r != FM_OK)
                return r;
        } while (fm__json_eat(t, ','));
        if (!fm__json_eat(t, close))
            return fm__json_expected(t, close == '}' ? "',' or '}'" : "',' or ']'", err);
        return FM_OK;
    }
    if (c == 't')
        return skip_literal(t, "true", err);
    if (c == 'f')
        return skip_literal(t, "false", err);
    if (c == 'n')
        return skip_literal(t, "null", err);
    return fm__json_number(t, &number, err);
}

/* ---- typed values, counts and elements -------------------------------------------------- */

fm_result fm__json_bool(fm__text *t, int *out, fm_error *err)
{
    fm__json_space(t);
    static const char *const words[2] = {"false", "true"};
    for (int v = 0; v < 2; v++) {
        size_t n = strlen(words[v]);
        if (t->size - t->pos >= n && memcmp(t->data + t->pos, words[v], n) == 0) {
            t->pos += n;
            *out = v;
            return FM_OK;
        }
    }
    return fm__json_expected(t, "true or false", err);
}

/* The number's text at `start` (up to `end`), shortened for a message. */
static void number_text(const fm__text *t, size_t start, size_t end, char *buf, size_t size)
{
    size_t n = end - start;
    if (n > 40)
        n = 40;
    snprintf(buf, size, "%.*s%s", (int)n, t->data + start, end - start > n ? "..." : "");
}

fm_result fm__json_float(fm__text *t, float *out, fm_error *err)
{
    fm__json_space(t);
    fm__text probe = *t;
    double wide;
    fm_result r = fm__json_number(&probe, &wide, err); /* JSON's grammar, and the number's end */
    if (r != FM_OK)
        return r;
    fm__text span;
    fm__text_span(&probe, t->pos, probe.pos, &span);
    float v;
    int ok = fm__text_float(&span, &v);
    fm__text_span_done(&probe, &span);
    fm__text_span_done(t, &probe);
    if (!ok) {
        char text[48];
        number_text(t, t->pos, probe.pos, text, sizeof text);
        return fm__fail_at(err, FM_ERR_NOT_FINITE, t->name, t->line, fm__text_column(t),
                           "expected a number within the float range (magnitude up to "
                           "3.40282347e+38), found %s",
                           text);
    }
    *t = probe;
    *out = v;
    return FM_OK;
}

fm_result fm__json_uint(fm__text *t, uint64_t max, uint64_t *out, fm_error *err)
{
    fm__json_space(t);
    fm__text probe = *t;
    double v;
    fm_result r = fm__json_number(&probe, &v, err);
    if (r != FM_OK)
        return r;
    if (!(v >= 0.0 && v <= (double)max && v == (double)(uint64_t)v)) {
        char text[48];
        number_text(t, t->pos, probe.pos, text, sizeof text);
        return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, fm__text_column(t),
                           "expected a whole number from 0 to %llu, found %s",
                           (unsigned long long)max, text);
    }
    *t = probe;
    *out = (uint64_t)v;
    return FM_OK;
}

fm_result fm__json_count(const fm__text *t, int depth, size_t *out, fm_error *err)
{
    fm__text c = *t;
    fm__json_space(&c);
    char open = c.pos < c.size ? c.data[c.pos] : '\0';
    if (open != '[' && open != '{')
        return fm__json_expected(&c, "an array or an object", err);
    if (depth >= FM__JSON_DEPTH_MAX)
        return fm__json_expected(&c, "less deeply nested values", err);
    c.pos++;
    char close = open == '{' ? '}' : ']';
    size_t n = 0;
    if (!fm__json_eat(&c, close)) {
        do {
            if (open == '{') {
                char name[1];
                fm_result r = fm__json_member(&c, name, sizeof name, err);
                if (r != FM_OK)
                    return r;
            }
            fm_result r = fm__json_skip(&c, depth + 1, err);
            if (r != FM_OK)
                return r;
            n++;
        } while (fm__json_eat(&c, ','));
        if (!fm__json_eat(&c, close))
            return fm__json_expected(&c, close == '}' ? "',' or '}'" : "',' or ']'", err);
    }
    *out = n;
    return FM_OK;
}

fm_result fm__json_element(fm__text *t, size_t index, int depth, fm_error *err)
{
    if (!fm__json_eat(t, '['))
        return fm__json_expected(t, "an array ('[')", err);
    for (size_t i = 0; i < index; i++) {
        fm_result r = fm__json_skip(t, depth + 1, err);
        if (r != FM_OK)
            return r;
        if (!fm__json_eat(t, ','))
            return fm__json_expected(t, "another element (',')", err);
    }
    fm__json_space(t);
    return FM_OK;
}
