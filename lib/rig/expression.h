/* The expression set's private layout, shared with the face instance and the built-in set. */
#ifndef FM_EXPRESSION_H
#define FM_EXPRESSION_H

#include "alloc.h"

#define FM__EXPRESSIONS_MAX 4096u
#define FM__EXPRESSION_UNITS_MAX 256u

typedef struct fm__expression {
    size_t block_size; /* this struct and its arrays are one allocation */
    char *name;
    uint32_t count;
    uint32_t *units; /* action unit indices in the rig */
    const char **unit_names;
    float *values;
} fm__expression;

struct fm_expressions {
    fm_allocator allocator;
    const fm_rig *rig;
    uint32_t count, capacity;
    fm__expression **items;
};

/* The name of expression i of the set, for fm__find_name. */
const char *fm__expression_name(const void *set, uint32_t i);

#endif
