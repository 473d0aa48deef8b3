#include "alloc.h"

#include <stdlib.h>
#include <string.h>

/* The default hooks keep the raw malloc pointer just before the aligned block, so that any
 * alignment up to FM_ALIGNMENT works without posix_memalign or C11 aligned_alloc. */
static void *default_alloc(void *user, size_t size, size_t alignment)
{
    (void)user;
    if (size > SIZE_MAX - alignment - sizeof(void *))
        return NULL;
    /* cppcheck-suppress pointerSize ; room for the block, the padding and one pointer */
    unsigned char *raw = malloc(size + alignment + sizeof(void *));
    if (!raw)
        return NULL;
    uintptr_t start = (uintptr_t)(raw + sizeof(void *));
    uintptr_t aligned = (start + alignment - 1) & ~(uintptr_t)(alignment - 1);
    memcpy((void *)(aligned - sizeof(void *)), &raw, sizeof raw);
    /* cppcheck-suppress memleak ; raw is kept just before the block, default_free takes it */
    return (void *)aligned;
}

static void default_free(void *user, void *ptr, size_t size)
{
    (void)user;
    (void)size;
    if (!ptr)
        return;
    void *raw;
    memcpy(&raw, (unsigned char *)ptr - sizeof(void *), sizeof raw);
    free(raw);
}

void fm__allocator_resolve(const fm_allocator *given, fm_allocator *out)
{
    if (given && given->alloc && given->free) {
        *out = *given;
    } else {
        out->user = NULL;
        out->alloc = default_alloc;
        out->free = default_free;
    }
}

void *fm__alloc(const fm_allocator *a, size_t size)
{
    return a->alloc(a->user, size ? size : 1, FM_ALIGNMENT);
}

void *fm__calloc(const fm_allocator *a, size_t count, size_t size)
{
    size_t total;
    if (fm__mul_size(count, size, &total) != 0)
        return NULL;
    void *p = fm__alloc(a, total);
    if (p)
        memset(p, 0, total ? total : 1);
    return p;
}

void fm__free(const fm_allocator *a, void *ptr, size_t size)
{
    if (ptr)
        a->free(a->user, ptr, size ? size : 1);
}

int fm__mul_size(size_t count, size_t size, size_t *out)
{
    if (size != 0 && count > SIZE_MAX / size)
        return -1;
    *out = count * size;
    return 0;
}
