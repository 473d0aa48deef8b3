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

/* Reads the caller's descriptor `src` (may be NULL: all defaults) into `dst`, which holds the
 * defaults and is dst_size bytes (this library's sizeof). The fields wholly inside the caller's
 * struct_size, rounded down to a multiple of the pointer size, are copied; the rest keep their
 * defaults; bytes past dst_size must be zero. dst's struct_size is set to dst_size. fn and what
 * name the function and the argument ("desc") in the message. FM_OK or FM_ERR_INVALID_ARG. */
fm_result fm__desc_read(fm_error *err, const char *fn, const char *what, void *dst,
                        size_t dst_size, const void *src);

/* Checks an array of `count` descriptors whose elements each carry struct_size: all the same,
 * at least 4 and a multiple of the pointer size. *out_stride receives it (the array's stride;
 * elem_size when count is 0). Read element i with fm__desc_read from array + i * stride. */
fm_result fm__desc_array(fm_error *err, const char *fn, const char *what, const void *array,
                         uint32_t count, size_t elem_size, size_t *out_stride);

/* Element i of a descriptor array of the given stride. */
static inline const void *fm__desc_at(const void *array, size_t stride, uint32_t i)
{
    return (const unsigned char *)array + (size_t)i * stride;
}

/* Copies the filled struct `src` (src_size bytes, struct_size first) into the caller's `dst`,
 * at most dst->struct_size bytes, keeping dst->struct_size. FM_OK, or FM_ERR_INVALID_ARG for a
 * NULL dst or a struct_size under 4. */
fm_result fm__info_write(void *dst, const void *src, size_t src_size);

/* fm__fail_in with the arguments given directly. */
fm_result fm__fail_where(fm_error *err, const char *where, fm_result code, const char *fmt, ...)
    FM_PRINTF(4, 5);

/* Passes on the failure of a public call made inside another: the inner message loses its own
 * leading "fm_name: " and is reported as "where: ..." (where: the function the caller called,
 * or a file's name). Returns code. */
fm_result fm__fail_from(fm_error *err, fm_result code, const char *where, const fm_error *inner);

/* The inner message fm__fail_from passes on: without its leading "fm_name: ", if it has one. */
const char *fm__inner_reason(const fm_error *inner);

/* Marks err (may be NULL) as success. */
void fm__ok(fm_error *err);

/* The system's description of errno value e, in buf (strerror is not thread-safe). */
const char *fm__errno_text(int e, char *buf, size_t size);

/* 0 when the stride can address x, y, z floats, else FM_ERR_BAD_STRIDE. */
fm_result fm__check_stride(uint32_t stride);

/* A position buffer's checks: FM_ERR_BAD_STRIDE, then FM_ERR_MISALIGNED (not 4-byte aligned),
 * else FM_OK. */
fm_result fm__check_buffer(const void *buffer, uint32_t stride);

#endif
