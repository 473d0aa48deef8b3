/* One allocation per object. A plan function lays the object out: it takes every array of the
 * object, in order, from a layout. It runs twice, the same code both times: once over no block,
 * only adding up the size, and once over the allocated block, where each take returns the
 * array's place. Sizes and places therefore cannot drift apart. A failed create then has
 * exactly one thing to free, and destroy frees one pointer.
 *
 *     static void plan(fm__layout *l, const desc *d, thing *t)   // t: the object, or scratch
 *     {
 *         FM_LAYOUT_TAKE(l, t->values, d->count);
 *         FM_LAYOUT_TAKE(l, t->name, strlen(d->name) + 1);
 *     }
 *     fm__layout l = fm__layout_sizing();  thing scratch;
 *     fm__layout_take(&l, 1, sizeof(thing)); plan(&l, d, &scratch);
 *     ... block = fm__alloc(a, l.size) ...
 *     l = fm__layout_over(block);  thing *t = fm__layout_take(&l, 1, sizeof *t);  plan(&l, d, t);
 */
#ifndef FM_BLOCK_H
#define FM_BLOCK_H

#include "alloc.h"

typedef struct fm__layout {
    unsigned char *block; /* NULL while sizing */
    size_t size;          /* bytes taken so far */
    int overflow;         /* set when a take did not fit in size_t */
} fm__layout;

/* A layout that only adds up sizes, and one that carves `block`. */
static inline fm__layout fm__layout_sizing(void)
{
    fm__layout l = {NULL, 0, 0};
    return l;
}
static inline fm__layout fm__layout_over(void *block)
{
    fm__layout l = {(unsigned char *)block, 0, 0};
    return l;
}

/* Takes count * elem bytes (may be 0) at the next FM_ALIGNMENT boundary. Returns their place in
 * the block, or NULL while sizing (and after an overflow). */
void *fm__layout_take(fm__layout *layout, size_t count, size_t elem);

/* The same at the next 8-byte boundary only: for small arrays that no vector loop reads, where
 * 64-byte alignment would cost more padding than data (a face's per-channel inputs). */
void *fm__layout_take_packed(fm__layout *layout, size_t count, size_t elem);

/* Takes `count` elements of ptr's type and points ptr at them. */
#define FM_LAYOUT_TAKE(layout, ptr, count)                                                         \
    ((ptr) = fm__layout_take((layout), (count), sizeof *(ptr)))
#define FM_LAYOUT_TAKE_PACKED(layout, ptr, count)                                                  \
    ((ptr) = fm__layout_take_packed((layout), (count), sizeof *(ptr)))

#endif
