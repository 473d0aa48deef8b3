#include "block.h"

/* Moves the layout past count * elem bytes at the next multiple of `align` (a power of two);
 * returns where they start. */
static size_t reserve(fm__layout *layout, size_t count, size_t elem, size_t align)
{
    size_t bytes;
    size_t start = (layout->size + align - 1) & ~(size_t)(align - 1);
    if (start < layout->size || fm__mul_size(count, elem, &bytes) != 0 ||
        bytes > SIZE_MAX - start) {
        layout->overflow = 1;
        return 0;
    }
    layout->size = start + bytes;
    return start;
}

void *fm__layout_take(fm__layout *layout, size_t count, size_t elem)
{
    size_t start = reserve(layout, count, elem, FM_ALIGNMENT);
    if (!layout->block || layout->overflow)
        return NULL;
    return layout->block + start;
}

void *fm__layout_take_packed(fm__layout *layout, size_t count, size_t elem)
{
    size_t start = reserve(layout, count, elem, sizeof(double));
    if (!layout->block || layout->overflow)
        return NULL;
    return layout->block + start;
}
