/* The text rule every reader follows (docs/formats.md, "Text"): the text is UTF-8 throughout,
 * comments and ignored parts included; a leading byte order mark is skipped; the first byte
 * that is not part of a well-formed character is FM_ERR_PARSE at its line:column; messages
 * quote input with every unprintable or ill-formed byte shown as '?'. */
#ifndef FM_UTF8_H
#define FM_UTF8_H

#include <stddef.h>

#include "error.h"
#include "text.h"

/* Length (1 to 4) of the well-formed UTF-8 character at s, n bytes available, or 0: no
 * overlong forms, no surrogates (U+D800..U+DFFF), nothing past U+10FFFF. */
size_t fm__utf8_char(const char *s, size_t n);

/* 1 when all n bytes are well-formed UTF-8. */
int fm__utf8_valid(const char *s, size_t n);

/* n bytes of s as messages quote input, into dst (size bytes, always NUL-terminated when size
 * > 0): printable characters as they are, and each control character (C0, DEL, C1) or byte
 * that is not part of a well-formed character as one '?'. The quote never grows, so dst may
 * be s. Returns how many bytes of s were quoted (fewer than n when dst is too small; a
 * character is never cut). */
size_t fm__utf8_quote(char *dst, size_t size, const char *s, size_t n);

/* What is at the cursor, for "found ..." in messages, with the quote above: "\"abc\"" (24
 * bytes at most, then "..."), "end of line" or "end of file". The cursor does not move. */
void fm__utf8_describe(const fm__text *t, char *buf, size_t size);

/* Moves a cursor at the start of its text past a UTF-8 byte order mark (EF BB BF), if there
 * is one; line 1's columns then count from the byte after it. */
void fm__text_skip_bom(fm__text *t);

/* FM_ERR_PARSE at byte `at` of the cursor's current line (`at` not before t->line_start):
 * "name:line:column: expected UTF-8 text, found byte 0xNN". */
fm_result fm__utf8_fail(const fm__text *t, size_t at, fm_error *err);

/* Checks the text from the cursor (which does not move) to the end of its line, or to the end
 * of the text; FM_OK, or fm__utf8_fail at the first ill-formed byte. */
fm_result fm__utf8_check_line(const fm__text *t, fm_error *err);
fm_result fm__utf8_check_rest(const fm__text *t, fm_error *err);

/* For a reader that checks its whole text first: fm__text_skip_bom, then fm__utf8_check_rest. */
fm_result fm__utf8_text_begin(fm__text *t, fm_error *err);

#endif
