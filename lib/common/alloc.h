/* Allocation through the caller's fm_allocator, or malloc/free when none was given. */
#ifndef FM_ALLOC_H
#define FM_ALLOC_H

#include "facemuscle/facemuscle.h"

/* The widest alignment any object asks for: SIMD rows of positions are 64-byte aligned. */
#define FM_ALIGNMENT 64u

/* Fills *out with the caller's hooks, or with the malloc/free ones when `given` is NULL or
 * incomplete (alloc or free missing). */
void fm__allocator_resolve(const fm_allocator *given, fm_allocator *out);

/* size bytes aligned to FM_ALIGNMENT, or NULL; a size of 0 is taken as 1. */
void *fm__alloc(const fm_allocator *a, size_t size);
/* size bytes, zeroed. */
void *fm__calloc(const fm_allocator *a, size_t count, size_t size);
/* ptr may be NULL; size is what was asked for. */
void fm__free(const fm_allocator *a, void *ptr, size_t size);

/* count * size without overflow: returns 0 and sets *out, or returns -1. */
int fm__mul_size(size_t count, size_t size, size_t *out);

#endif
