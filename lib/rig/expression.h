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

/* fm_expressions_create, with messages naming fn, the function the caller called: a face that
 * builds its own set passes "fm_face_create". */
fm_result fm__expressions_create(const fm_rig *rig, const fm_expressions_desc *desc,
                                 fm_expressions **out, fm_error *err, const char *fn);

/* Adds the expression d (a full-size descriptor, not the caller's) to the set. A failure
 * leaves the set unchanged and reads "where: ..." (where names the function and the
 * expression). */
fm_result fm__expressions_add(fm_expressions *set, const fm_expression_desc *d, const char *where,
                              fm_error *err);

/* How many built-in expressions there are. */
uint32_t fm__builtin_expression_count(void);

/* Adds the built-in expressions to the set. When the set's rig lacks action units they use,
 * adds nothing and fails with FM_ERR_NOT_FOUND naming every missing unit under fn. */
fm_result fm__expressions_add_builtin(fm_expressions *set, const char *fn, fm_error *err);

/* The name of expression i of the set, for fm__find_name. */
const char *fm__expression_name(const void *set, uint32_t i);

#endif
