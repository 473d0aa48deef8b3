/* One allocation per object: a layout pass reserves every array at a 64-byte aligned offset,
 * then the arrays are carved out of a single block. A failed create then has exactly one thing
 * to free, and destroy frees one pointer. */
#ifndef FM_BLOCK_H
#define FM_BLOCK_H

#include "alloc.h"

typedef struct fm__layout {
    size_t size;  /* bytes reserved so far */
    int overflow; /* set when a reservation did not fit in size_t */
} fm__layout;

/* Reserves count * elem bytes (may be 0) and returns their offset in the block. */
size_t fm__layout_reserve(fm__layout *layout, size_t count, size_t elem);

/* Pointer to the array reserved at `offset` within `block`. */
#define FM_CARVE(type, block, offset) ((type *)(void *)((unsigned char *)(block) + (offset)))

#endif
