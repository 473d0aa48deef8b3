/* A cursor over a text file for the loaders: tokens, numbers and 1-based line:column positions,
 * independent of the C locale. */
#ifndef FM_TEXT_H
#define FM_TEXT_H

#include <stddef.h>

#include "alloc.h"

typedef struct fm__text {
    const char *data;
    size_t size;
    size_t pos;
    size_t line_start; /* offset of the current line's first byte */
    uint32_t line;     /* 1-based */
    const char *name;  /* the path, for messages */
    /* The locale's decimal point, found once per cursor (finding it formats a number): state
     * 0 not yet, 1 it is '.', 2 it is `point`. A zeroed cursor is valid. */
    uint8_t point_state;
    char point[15];
} fm__text;

/* The largest file a loader reads unless told otherwise (max_file_bytes 0): 256 MiB. */
#define FM_TEXT_FILE_BYTES_DEFAULT ((uint64_t)256 << 20)

/* Reads the whole file into a new NUL-terminated buffer of *out_size + 1 bytes (free it with
 * fm__free(a, buffer, *out_size + 1)), needing no more memory than that. Only a regular file
 * of at most FM_TEXT_FILE_BYTES_DEFAULT bytes is read: a directory, FIFO, socket or device is
 * refused before it is opened for reading, a larger file from its size (and one that grows
 * past the limit while read). Returns FM_OK, FM_ERR_IO ("path: is a directory", "path: not a
 * regular file (a FIFO)", "path: cannot open: <reason>", "path: read error: <reason>"),
 * FM_ERR_TOO_LARGE ("path: N bytes, larger than the limit of M bytes") or
 * FM_ERR_OUT_OF_MEMORY, with err filled in and *out NULL on failure. */
fm_result fm__text_read_file(const fm_allocator *a, const char *path, char **out, size_t *out_size,
                             fm_error *err);

/* The same with a limit of max_bytes (0: the default), the caller's max_file_bytes, which the
 * message of a file too large names. */
fm_result fm__text_read_file_limited(const fm_allocator *a, const char *path, uint64_t max_bytes,
                                     char **out, size_t *out_size, fm_error *err);

void fm__text_init(fm__text *t, const char *data, size_t size, const char *name);

/* A cursor over bytes [begin, end) of t's text that shares t's decimal-point cache
 * (fm__text_span), and the cache handed back to t afterwards (fm__text_span_done), so that
 * reading many short spans finds the locale's decimal point once. */
void fm__text_span(const fm__text *t, size_t begin, size_t end, fm__text *span);
void fm__text_span_done(fm__text *t, const fm__text *span);

/* 1-based column of the cursor. */
uint32_t fm__text_column(const fm__text *t);

/* Skips spaces, tabs and other blanks on the current line (not the line break). */
void fm__text_skip_blanks(fm__text *t);

/* 1 at a line break or at the end of the text (after fm__text_skip_blanks). */
int fm__text_at_eol(const fm__text *t);
int fm__text_at_end(const fm__text *t);

/* Moves to the start of the next line (past "\n", "\r\n" or "\r"). */
void fm__text_next_line(fm__text *t);

/* The run of non-blank bytes at the cursor, which moves past it; its length is returned
 * (0 at a line end). */
size_t fm__text_token(fm__text *t, const char **out_start);

/* The longest number text fm__text_float accepts, in bytes. */
#define FM_TEXT_NUMBER_MAX 400
#define FM_TEXT_NUMBER_MAX_TEXT "400"

/* A decimal floating-point number ([sign] digits [. digits] [e [sign] digits]) at the cursor,
 * after blanks. On success returns 1 and moves past it; a number that does not fit a finite
 * float also returns 0. On failure the cursor is left at the start of the offending token. */
int fm__text_float(fm__text *t, float *out);

/* For messages after fm__text_float refused a token of n bytes at s: 1 when all of it is a
 * decimal number in the grammar above (then it was too long or beyond the float range), and 1
 * when it spells a non-finite value strtof knows ("inf", "infinity", "nan", "nan(...)", any
 * case, optional sign). */
int fm__text_is_decimal(const char *s, size_t n);
int fm__text_is_non_finite_word(const char *s, size_t n);

/* The same for a double: times in tracks need more than a float's 7 digits. */
int fm__text_double(fm__text *t, double *out);

/* A decimal integer ([sign] digits) that fits int64; as fm__text_float. */
int fm__text_int(fm__text *t, long long *out);

/* Formats a float with 9 significant digits and '.' as the decimal point whatever the locale,
 * so that fm__text_float reads back the same float. buf should hold 32 bytes; returns the
 * length of the text, as snprintf does. */
int fm__format_float(char *buf, size_t size, float value);

#endif
