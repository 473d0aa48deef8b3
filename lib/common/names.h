/* Unique names: the mesh's groups and landmarks and the layer's muscles are looked up by name,
 * so each kind must not repeat one. Sorting finds repeats in O(n log n). */
#ifndef FM_NAMES_H
#define FM_NAMES_H

#include <stdint.h>

typedef struct fm__name_ref {
    const char *name;
    uint32_t index; /* position in the caller's array */
} fm__name_ref;

/* Sorts refs by name (ties by index). Returns 1 and the two indices (*first < *second) of the
 * first repeated name in that order, or 0 when all names differ. */
int fm__sort_names(fm__name_ref *refs, uint32_t count, uint32_t *first, uint32_t *second);

/* Looks a name up in a list of `count` names reached through get(owner, i); returns the index
 * or UINT32_MAX. Lookups by name are rare (setup, not frames) and the lists short, so a linear
 * scan is simplest. */
uint32_t fm__find_name(const char *name, uint32_t count, const char *(*get)(const void *, uint32_t),
                       const void *owner);

#endif
