#include "block.h"

size_t fm__layout_reserve(fm__layout *layout, size_t count, size_t elem)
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
