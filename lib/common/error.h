/* Filling the caller's fm_error. */
#ifndef FM_ERROR_H
#define FM_ERROR_H

#include <stdarg.h>

#include "facemuscle/facemuscle.h"

#if defined(__GNUC__)
#define FM_PRINTF(f, a) __attribute__((format(printf, f, a)))
#else
#define FM_PRINTF(f, a)
#endif

/* Sets err (may be NULL) to `code` with a formatted message and returns code. */
fm_result fm__fail(fm_error *err, fm_result code, const char *fmt, ...) FM_PRINTF(3, 4);

/* The same for a position in a file: the message reads "name:line:column: <formatted>". */
fm_result fm__fail_at(fm_error *err, fm_result code, const char *name, uint32_t line,
                      uint32_t column, const char *fmt, ...) FM_PRINTF(6, 7);

/* The same for an element of a call's input: the message reads "where: <formatted>". For the
 * small varargs wrappers that name what they check (a muscle, an action unit, ...). */
fm_result fm__fail_in(fm_error *err, fm_result code, const char *where, const char *fmt, va_list ap)
    FM_PRINTF(4, 0);

/* The opening checks of an fm_<object>_create(desc, out, err): desc and out not NULL, and
 * desc's struct_size (given; 0 when desc is NULL) equal to `expected`, the size this library
 * was built with. fn names the function, out_name its output parameter, initialiser the _default() that fills the size in.
 * Returns FM_OK or FM_ERR_INVALID_ARG with the message set. */
fm_result fm__check_desc(fm_error *err, const char *fn, const void *desc, uint32_t struct_size,
                         size_t expected, const void *out, const char *out_name,
                         const char *initialiser);

/* fm__fail_in with the arguments given directly. */
fm_result fm__fail_where(fm_error *err, const char *where, fm_result code, const char *fmt, ...)
    FM_PRINTF(4, 5);

/* Marks err (may be NULL) as success. */
void fm__ok(fm_error *err);

/* The system's description of errno value e, in buf (strerror is not thread-safe). */
const char *fm__errno_text(int e, char *buf, size_t size);

/* 0 when the stride can address x, y, z floats, else FM_ERR_BAD_STRIDE. */
fm_result fm__check_stride(uint32_t stride);

#endif
