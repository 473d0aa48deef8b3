#include "block.h"

/* Moves the layout past count * elem bytes at the next boundary; returns where they start. */
static size_t reserve(fm__layout *layout, size_t count, size_t elem)
{
    size_t bytes;
    size_t start = (layout->size + FM_ALIGNMENT - 1) & ~(size_t)(FM_ALIGNMENT - 1);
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
    size_t start = reserve(layout, count, elem);
    if (!layout->block || layout->overflow)
        return NULL;
    return layout->block + start;
}
