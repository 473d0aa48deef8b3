#include "names.h"

#include <stdlib.h>
#include <string.h>

static int by_name(const void *a, const void *b)
{
    const fm__name_ref *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    return c ? c : (x->index > y->index) - (x->index < y->index);
}

int fm__sort_names(fm__name_ref *refs, uint32_t count, uint32_t *first, uint32_t *second)
{
    if (count > 1)
        qsort(refs, count, sizeof *refs, by_name);
    for (uint32_t i = 1; i < count; i++)
        if (strcmp(refs[i - 1].name, refs[i].name) == 0) {
            *first = refs[i - 1].index;
            *second = refs[i].index;
            return 1;
        }
    return 0;
}

uint32_t fm__find_name(const char *name, uint32_t count, const char *(*get)(const void *, uint32_t),
                       const void *owner)
{
    for (uint32_t i = 0; i < count; i++)
        if (strcmp(get(owner, i), name) == 0)
            return i;
    return UINT32_MAX;
}
