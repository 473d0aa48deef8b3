/* Expressions: named, weighted sets of a rig's action units. The set can grow at run time; each
 * expression is one allocation, so adding one never moves another's strings. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "expression.h"
#include "names.h"
#include "rig.h"

void fm_expression_desc_default(fm_expression_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

fm_result fm_expressions_create(const fm_rig *rig, const fm_allocator *allocator,
                                fm_expressions **out, fm_error *err)
{
    if (out)
        *out = NULL;
    if (!rig || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_expressions_create: rig and out must not be NULL");
    fm_allocator a;
    fm__allocator_resolve(allocator, &a);
    fm_expressions *set = fm__calloc(&a, 1, sizeof *set);
    if (!set)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_expressions_create: out of memory");
    set->allocator = a;
    set->rig = rig;
    *out = set;
    fm__ok(err);
    return FM_OK;
}

void fm_expressions_destroy(fm_expressions *set)
{
    if (!set)
        return;
    fm_allocator a = set->allocator;
    for (uint32_t i = 0; i < set->count; i++)
        fm__free(&a, set->items[i], set->items[i]->block_size);
    fm__free(&a, set->items, set->capacity * sizeof *set->items);
    fm__free(&a, set, sizeof *set);
}

const char *fm__expression_name(const void *set, uint32_t i)
{
    return ((const fm_expressions *)set)->items[i]->name;
}

static fm_result fail_expression(fm_error *err, const char *name, fm_result code, const char *fmt,
                                 ...) FM_PRINTF(4, 5);

static fm_result fail_expression(fm_error *err, const char *name, fm_result code, const char *fmt,
                                 ...)
{
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "fm_expressions_add: '%s'", name ? name : "");
    va_list ap;
    va_start(ap, fmt);
    fm__fail_in(err, code, where, fmt, ap);
    va_end(ap);
    return code;
}

static fm_result check_expression(const fm_expressions *set, const fm_expression_desc *d,
                                  uint32_t *units, fm_error *err)
{
#define EX_FAIL(code, ...) fail_expression(err, d->name, (code), __VA_ARGS__)
    if (d->struct_size != sizeof *d)
        return EX_FAIL(FM_ERR_INVALID_ARG,
                       "struct_size is %u, expected %u (call fm_expression_desc_default)",
                       (unsigned)d->struct_size, (unsigned)sizeof *d);
    if (!d->name || !d->name[0])
        return EX_FAIL(FM_ERR_INVALID_ARG, "an expression needs a non-empty name");
    if (d->count > 0 && (!d->action_units || !d->values))
        return EX_FAIL(FM_ERR_INVALID_ARG, "%u action units but no names or values",
                       (unsigned)d->count);
    if (d->count > FM__EXPRESSION_UNITS_MAX)
        return EX_FAIL(FM_ERR_TOO_LARGE, "%u action units (at most %u)", (unsigned)d->count,
                       FM__EXPRESSION_UNITS_MAX);
    if (fm__find_name(d->name, set->count, fm__expression_name, set) != UINT32_MAX)
        return EX_FAIL(FM_ERR_DUPLICATE_NAME, "the set already has an expression of that name");
    if (set->count >= FM__EXPRESSIONS_MAX)
        return EX_FAIL(FM_ERR_TOO_LARGE, "the set is full (%u expressions)", FM__EXPRESSIONS_MAX);
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "fm_expressions_add: '%s'", d->name);
    return fm__rig_resolve_units(set->rig, d->action_units, d->values, d->count, units, where, err);
#undef EX_FAIL
}

fm_result fm_expressions_add(fm_expressions *set, const fm_expression_desc *desc, fm_error *err)
{
    if (!set || !desc)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_expressions_add: expressions and desc must not be NULL");
    uint32_t units[FM__EXPRESSION_UNITS_MAX];
    fm_result r = check_expression(set, desc, units, err);
    if (r != FM_OK)
        return r;
    fm__layout l = {0, 0};
    fm__layout_reserve(&l, 1, sizeof(fm__expression));
    size_t oname = fm__layout_reserve(&l, strlen(desc->name) + 1, 1);
    size_t ounits = fm__layout_reserve(&l, desc->count, sizeof(uint32_t));
    size_t onames = fm__layout_reserve(&l, desc->count, sizeof(const char *));
    size_t ovalues = fm__layout_reserve(&l, desc->count, sizeof(float));
    /* Room for one more pointer first, so that nothing can fail after the new block exists. */
    fm__expression **items = set->items;
    uint32_t capacity = set->capacity;
    if (set->count == capacity) {
        capacity = capacity ? 2 * capacity : 16;
        items = fm__alloc(&set->allocator, capacity * sizeof *items);
        if (!items)
            return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_expressions_add: out of memory");
    }
    unsigned char *block = fm__calloc(&set->allocator, 1, l.size);
    if (!block) {
        if (items != set->items)
            fm__free(&set->allocator, items, capacity * sizeof *items);
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_expressions_add: out of memory");
    }
    fm__expression *e = FM_CARVE(fm__expression, block, 0);
    e->block_size = l.size;
    e->name = FM_CARVE(char, block, oname);
    strcpy(e->name, desc->name);
    e->count = desc->count;
    e->units = FM_CARVE(uint32_t, block, ounits);
    e->unit_names = FM_CARVE(const char *, block, onames);
    e->values = FM_CARVE(float, block, ovalues);
    for (uint32_t k = 0; k < desc->count; k++) {
        e->units[k] = units[k];
        e->unit_names[k] = set->rig->action_units[units[k]].name;
        e->values[k] = desc->values[k];
    }
    if (items != set->items) {
        if (set->count)
            memcpy(items, set->items, set->count * sizeof *items);
        fm__free(&set->allocator, set->items, set->capacity * sizeof *set->items);
        set->items = items;
        set->capacity = capacity;
    }
    set->items[set->count++] = e;
    fm__ok(err);
    return FM_OK;
}

const fm_rig *fm_expressions_rig(const fm_expressions *set) { return set ? set->rig : NULL; }
uint32_t fm_expressions_count(const fm_expressions *set) { return set ? set->count : 0; }

fm_result fm_expressions_find(const fm_expressions *set, const char *name, uint32_t *out_index)
{
    if (!set || !name || !out_index)
        return FM_ERR_INVALID_ARG;
    uint32_t i = fm__find_name(name, set->count, fm__expression_name, set);
    if (i == UINT32_MAX)
        return FM_ERR_NOT_FOUND;
    *out_index = i;
    return FM_OK;
}

fm_result fm_expressions_get(const fm_expressions *set, uint32_t index, fm_expression_desc *out)
{
    if (!set || !out)
        return FM_ERR_INVALID_ARG;
    if (index >= set->count)
        return FM_ERR_INDEX_RANGE;
    const fm__expression *e = set->items[index];
    fm_expression_desc_default(out);
    out->name = e->name;
    out->action_units = e->unit_names;
    out->values = e->values;
    out->count = e->count;
    return FM_OK;
}
