/* The activation table's private constructor, for the loaders that fill one. */
#ifndef FM_ACTIVATION_TABLE_H
#define FM_ACTIVATION_TABLE_H

#ifndef FM_EXPERIMENTAL
#define FM_EXPERIMENTAL /* the table is declared in the header's experimental block */
#endif

#include <stddef.h>

#include "alloc.h"

/* Builds a table of `count` rows of `width` values in one allocation from `allocator` (NULL:
 * malloc/free), for the loader fn that messages name. names[r] is copied; values holds
 * count * width floats, row after row. Names must be non-empty; the caller ensures they are
 * distinct (it knows where each came from, for the message).
 * Returns FM_OK, FM_ERR_INVALID_ARG (NULL pointers, width 0, a bad name), FM_ERR_NOT_FINITE,
 * FM_ERR_TOO_LARGE or FM_ERR_OUT_OF_MEMORY; on failure *out is NULL. */
fm_result fm__activation_table_create(const fm_allocator *allocator, const char *fn, uint32_t count,
                                      uint32_t width, const char *const *names, const float *values,
                                      fm_activation_table **out, fm_error *err);

#endif
