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

void fm_expressions_desc_default(fm_expressions_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
    desc->builtin = 1;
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

/* ---- adding one expression --------------------------------------------------------------- */

/* Checks d against the set and resolves its action units into units[]. */
static fm_result check_expression(const fm_expressions *set, const fm_expression_desc *d,
                                  uint32_t *units, const char *where, fm_error *err)
{
    if (!d->name || !d->name[0])
        return fm__fail_where(err, where, FM_ERR_INVALID_ARG,
                              "an expression needs a non-empty name");
    if (d->count > 0 && (!d->action_units || !d->values))
        return fm__fail_where(
            err, where, FM_ERR_INVALID_ARG, "%u action units but action_units %s and values %s",
            (unsigned)d->count, d->action_units ? "set" : "NULL", d->values ? "set" : "NULL");
    if (d->count > FM__EXPRESSION_UNITS_MAX)
        return fm__fail_where(err, where, FM_ERR_TOO_LARGE, "%u action units (at most %u)",
                              (unsigned)d->count, FM__EXPRESSION_UNITS_MAX);
    if (fm__find_name(d->name, set->count, fm__expression_name, set) != UINT32_MAX)
        return fm__fail_where(err, where, FM_ERR_DUPLICATE_NAME,
                              "the set already has an expression of that name");
    if (set->count >= FM__EXPRESSIONS_MAX)
        return fm__fail_where(err, where, FM_ERR_TOO_LARGE, "the set is full (%u expressions)",
                              FM__EXPRESSIONS_MAX);
    return fm__rig_resolve_units(set->rig, d->action_units, d->values, d->count, units, where, err);
}

/* An expression's block: the struct, then its name and its count units, names and values. */
static void plan_expression(fm__layout *l, const fm_expression_desc *d, fm__expression *e)
{
    FM_LAYOUT_TAKE(l, e->name, strlen(d->name) + 1);
    FM_LAYOUT_TAKE(l, e->units, d->count);
    FM_LAYOUT_TAKE(l, e->unit_names, d->count);
    FM_LAYOUT_TAKE(l, e->values, d->count);
}

fm_result fm__expressions_add(fm_expressions *set, const fm_expression_desc *d, const char *where,
                              fm_error *err)
{
    uint32_t units[FM__EXPRESSION_UNITS_MAX];
    fm_result r = check_expression(set, d, units, where, err);
    if (r != FM_OK)
        return r;
    fm__expression sizing;
    fm__layout l = fm__layout_sizing();
    fm__layout_take(&l, 1, sizeof sizing);
    plan_expression(&l, d, &sizing);
    if (l.overflow)
        return fm__fail_where(err, where, FM_ERR_TOO_LARGE,
                              "the expression would not fit in memory");
    /* Room for one more pointer first, so that nothing can fail after the new block exists. */
    fm__expression **items = set->items;
    uint32_t capacity = set->capacity;
    if (set->count == capacity) {
        capacity = capacity ? 2 * capacity : 16;
        items = fm__alloc(&set->allocator, capacity * sizeof *items);
        if (!items)
            return fm__fail_where(err, where, FM_ERR_OUT_OF_MEMORY, "out of memory");
    }
    void *block = fm__calloc(&set->allocator, 1, l.size);
    if (!block) {
        if (items != set->items)
            fm__free(&set->allocator, items, capacity * sizeof *items);
        return fm__fail_where(err, where, FM_ERR_OUT_OF_MEMORY, "out of memory");
    }
    size_t size = l.size;
    l = fm__layout_over(block);
    fm__expression *e = fm__layout_take(&l, 1, sizeof *e);
    plan_expression(&l, d, e);
    e->block_size = size;
    strcpy(e->name, d->name);
    e->count = d->count;
    for (uint32_t k = 0; k < d->count; k++) {
        e->units[k] = units[k];
        e->unit_names[k] = set->rig->action_units[units[k]].name;
        e->values[k] = d->values[k];
    }
    if (items != set->items) {
        if (set->count)
            memcpy(items, set->items, set->count * sizeof *items);
        fm__free(&set->allocator, set->items, set->capacity * sizeof *set->items);
        set->items = items;
        set->capacity = capacity;
    }
    set->items[set->count++] = e;
    return FM_OK;
}

fm_result fm_expressions_add(fm_expressions *set, const fm_expression_desc *desc, fm_error *err)
{
    static const char fn[] = "fm_expressions_add";
    if (!set || !desc)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: expressions and desc must not be NULL", fn);
    fm_expression_desc d;
    fm_expression_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "%s: '%s'", fn, d.name ? d.name : "");
    r = fm__expressions_add(set, &d, where, err);
    if (r == FM_OK)
        fm__ok(err);
    return r;
}

/* ---- creating a set ---------------------------------------------------------------------- */

/* Adds expression i of the caller's array (of the given stride). */
static fm_result add_given(fm_expressions *set, const fm_expressions_desc *d, size_t stride,
                           uint32_t i, const char *fn, fm_error *err)
{
    char what[64];
    snprintf(what, sizeof what, "desc->expressions[%u]", (unsigned)i);
    fm_expression_desc e;
    fm_expression_desc_default(&e);
    fm_result r =
        fm__desc_read(err, fn, what, &e, sizeof e, fm__desc_at(d->expressions, stride, i));
    if (r != FM_OK)
        return r;
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "%s: %s '%s'", fn, what, e.name ? e.name : "");
    return fm__expressions_add(set, &e, where, err);
}

fm_result fm_expressions_create(const fm_rig *rig, const fm_expressions_desc *desc,
                                fm_expressions **out, fm_error *err)
{
    return fm__expressions_create(rig, desc, out, err, "fm_expressions_create");
}

fm_result fm__expressions_create(const fm_rig *rig, const fm_expressions_desc *desc,
                                 fm_expressions **out, fm_error *err, const char *fn)
{
    if (out)
        *out = NULL;
    if (!rig || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: rig and out must not be NULL", fn);
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    if (d.builtin > 1)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->builtin must be 0 or 1 (got %u)", fn,
                        (unsigned)d.builtin);
    size_t stride;
    r = fm__desc_array(err, fn, "desc->expressions", d.expressions, d.expression_count,
                       sizeof *d.expressions, &stride);
    if (r != FM_OK)
        return r;
    uint32_t builtin = d.builtin ? fm__builtin_expression_count() : 0;
    if (d.expression_count > FM__EXPRESSIONS_MAX - builtin)
        return fm__fail(err, FM_ERR_TOO_LARGE, "%s: %u expressions and %u built-in (at most %u)",
                        fn, (unsigned)d.expression_count, (unsigned)builtin, FM__EXPRESSIONS_MAX);
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    fm_expressions *set = fm__calloc(&a, 1, sizeof *set);
    if (!set)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    set->allocator = a;
    set->rig = rig;
    if (d.builtin)
        r = fm__expressions_add_builtin(set, fn, err);
    for (uint32_t i = 0; r == FM_OK && i < d.expression_count; i++)
        r = add_given(set, &d, stride, i, fn, err);
    if (r != FM_OK) {
        fm_expressions_destroy(set);
        return r;
    }
    *out = set;
    fm__ok(err);
    return FM_OK;
}

/* ---- queries ----------------------------------------------------------------------------- */

fm_result fm_expressions_get_info(const fm_expressions *set, fm_expressions_info *info)
{
    if (!set)
        return FM_ERR_INVALID_ARG;
    fm_expressions_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.expression_count = set->count;
    local.rig = set->rig;
    return fm__info_write(info, &local, sizeof local);
}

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
    fm_expression_desc local;
    fm_expression_desc_default(&local);
    local.name = e->name;
    local.action_units = e->unit_names;
    local.values = e->values;
    local.count = e->count;
    return fm__info_write(out, &local, sizeof local);
}
