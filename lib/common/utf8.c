/* The shared text rule of utf8.h: well-formed UTF-8 (Unicode's table 3-7), the byte order
 * mark, the check with its line:column, and how messages quote input. */
#include "utf8.h"

#include <stdint.h>
#include <stdio.h>
#include <string.h>

size_t fm__utf8_char(const char *s, size_t n)
{
    const unsigned char *u = (const unsigned char *)s;
    if (n == 0)
        return 0;
    unsigned c = u[0];
    if (c < 0x80)
        return 1;
    /* The second byte's range depends on the first: it is what excludes overlong forms,
     * surrogates and code points past U+10FFFF. */
    size_t len;
    unsigned lo = 0x80, hi = 0xbf;
    if (c >= 0xc2 && c <= 0xdf)
        len = 2;
    else if (c >= 0xe0 && c <= 0xef)
        len = 3, lo = c == 0xe0 ? 0xa0 : 0x80, hi = c == 0xed ? 0x9f : 0xbf;
    else if (c >= 0xf0 && c <= 0xf4)
        len = 4, lo = c == 0xf0 ? 0x90 : 0x80, hi = c == 0xf4 ? 0x8f : 0xbf;
    else
        return 0;
    if (n < len || u[1] < lo || u[1] > hi)
        return 0;
    for (size_t k = 2; k < len; k++)
        if ((u[k] & 0xc0) != 0x80)
            return 0;
    return len;
}

/* Offset of the first ill-formed byte in s[from, to), or `to`. */
static size_t first_invalid(const char *s, size_t from, size_t to)
{
    size_t i = from;
    while (i < to) {
        if (to - i >= 8) { /* eight bytes at a time while they are ASCII, as most text is */
            uint64_t word;
            memcpy(&word, s + i, 8);
            if ((word & UINT64_C(0x8080808080808080)) == 0) {
                i += 8;
                continue;
            }
        }
        if ((unsigned char)s[i] < 0x80) {
            i++;
            continue;
        }
        size_t len = fm__utf8_char(s + i, to - i);
        if (len == 0)
            return i;
        i += len;
    }
    return to;
}

int fm__utf8_valid(const char *s, size_t n) { return first_invalid(s, 0, n) == n; }

size_t fm__utf8_quote(char *dst, size_t size, const char *s, size_t n)
{
    if (size == 0)
        return 0;
    size_t in = 0, out = 0;
    while (in < n) {
        unsigned char c = (unsigned char)s[in];
        size_t len = c < 0x80 ? 1 : fm__utf8_char(s + in, n - in);
        /* C0 controls and DEL, C1 controls (U+0080..U+009F, C2 80..9F), ill-formed bytes. */
        int shown = len > 0 && !(len == 1 && (c < 0x20 || c == 0x7f)) &&
                    !(len == 2 && c == 0xc2 && (unsigned char)s[in + 1] < 0xa0);
        size_t take = len > 0 ? len : 1, put = shown ? len : 1;
        if (out + put + 1 > size)
            break;
        if (shown)
            memmove(dst + out, s + in, put);
        else
            dst[out] = '?';
        out += put;
        in += take;
    }
    dst[out] = '\0';
    return in;
}

void fm__utf8_describe(const fm__text *t, char *buf, size_t size)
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
    char shown[25];
    size_t quoted = fm__utf8_quote(shown, sizeof shown, start, len);
    snprintf(buf, size, "\"%s%s\"", shown, quoted < len ? "..." : "");
}

void fm__text_skip_bom(fm__text *t)
{
    if (t->pos == 0 && t->size >= 3 && memcmp(t->data, "\xef\xbb\xbf", 3) == 0) {
        t->pos = 3;
        t->line_start = 3;
    }
}

fm_result fm__utf8_fail(const fm__text *t, size_t at, fm_error *err)
{
    return fm__fail_at(err, FM_ERR_PARSE, t->name, t->line, (uint32_t)(at - t->line_start + 1),
                       "expected UTF-8 text, found byte 0x%02x",
                       (unsigned)(unsigned char)t->data[at]);
}

/* fm__utf8_fail at `bad`, found on a later line than the cursor's: the line breaks between
 * are counted as fm__text_next_line counts them ("\n", "\r\n" or "\r", one line each). */
static fm_result fail_later(const fm__text *t, size_t bad, fm_error *err)
{
    fm__text at = *t;
    for (size_t k = at.pos; k < bad; k++) {
        char c = at.data[k];
        if (c == '\r' && k + 1 < bad && at.data[k + 1] == '\n')
            k++;
        if (c == '\n' || c == '\r') {
            at.line++;
            at.line_start = k + 1;
        }
    }
    return fm__utf8_fail(&at, bad, err);
}

fm_result fm__utf8_check_line(const fm__text *t, fm_error *err)
{
    size_t end = t->pos;
    while (end < t->size && t->data[end] != '\n' && t->data[end] != '\r')
        end++;
    size_t bad = first_invalid(t->data, t->pos, end);
    return bad < end ? fm__utf8_fail(t, bad, err) : FM_OK;
}

fm_result fm__utf8_check_rest(const fm__text *t, fm_error *err)
{
    size_t bad = first_invalid(t->data, t->pos, t->size);
    return bad < t->size ? fail_later(t, bad, err) : FM_OK;
}

fm_result fm__utf8_text_begin(fm__text *t, fm_error *err)
{
    fm__text_skip_bom(t);
    return fm__utf8_check_rest(t, err);
}
