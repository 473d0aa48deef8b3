/* Activation tables: named rows of one activation per muscle, in one allocation. */
#include "activation_table.h"

#include <math.h>
#include <string.h>

#include "block.h"
#include "error.h"

struct fm_activation_table {
    fm_allocator allocator;
    size_t block_size; /* the single allocation holding this struct and its arrays */
    uint32_t count;
    uint32_t width;
    char **names;  /* count NUL-terminated names, carved from the block */
    float *values; /* count * width values, row after row */
};

/* The table's arrays after its struct: the name pointers, the values, then each name's bytes. */
static void plan_table(fm__layout *l, fm_activation_table *t, size_t cells,
                       const char *const *names)
{
    FM_LAYOUT_TAKE(l, t->names, t->count);
    FM_LAYOUT_TAKE(l, t->values, cells);
    for (uint32_t r = 0; r < t->count; r++) {
        char *name;
        FM_LAYOUT_TAKE(l, name, strlen(names[r]) + 1);
        if (t->names) /* NULL while sizing */
            t->names[r] = name;
    }
}

fm_result fm__activation_table_create(const fm_allocator *allocator, const char *fn, uint32_t count,
                                      uint32_t width, const char *const *names, const float *values,
                                      fm_activation_table **out, fm_error *err)
{
    if (out)
        *out = NULL;
    if (!out || (count > 0 && (!names || !values)))
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out, names and values must not be NULL", fn);
    if (width == 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: width must be > 0", fn);
    size_t cells;
    if (fm__mul_size(count, width, &cells) != 0)
        return fm__fail(err, FM_ERR_TOO_LARGE, "%s: %u rows of %u is too large", fn,
                        (unsigned)count, (unsigned)width);
    for (uint32_t r = 0; r < count; r++)
        if (!names[r] || !names[r][0])
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: row %u has no name", fn, (unsigned)r);
    for (size_t i = 0; i < cells; i++)
        if (!isfinite(values[i]))
            return fm__fail(err, FM_ERR_NOT_FINITE, "%s: row %u value %u is not finite", fn,
                            (unsigned)(i / width), (unsigned)(i % width));

    fm__layout l = fm__layout_sizing();
    fm_activation_table sizing;
    memset(&sizing, 0, sizeof sizing);
    sizing.count = count;
    fm__layout_take(&l, 1, sizeof sizing);
    plan_table(&l, &sizing, cells, names);
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, "%s: the table is too large", fn);

    fm_allocator a;
    fm__allocator_resolve(allocator, &a);
    unsigned char *block = fm__alloc(&a, l.size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory (%zu bytes)", fn, l.size);

    size_t size = l.size;
    l = fm__layout_over(block);
    fm_activation_table *t = fm__layout_take(&l, 1, sizeof *t);
    memset(t, 0, sizeof *t);
    t->allocator = a;
    t->block_size = size;
    t->count = count;
    t->width = width;
    plan_table(&l, t, cells, names);
    if (cells)
        memcpy(t->values, values, cells * sizeof *t->values);
    for (uint32_t r = 0; r < count; r++)
        memcpy(t->names[r], names[r], strlen(names[r]) + 1);
    *out = t;
    fm__ok(err);
    return FM_OK;
}

void fm_activation_table_destroy(fm_activation_table *table)
{
    if (!table)
        return;
    fm_allocator a = table->allocator;
    fm__free(&a, table, table->block_size);
}

fm_result fm_activation_table_get_info(const fm_activation_table *table,
                                       fm_activation_table_info *info)
{
    if (!table || !info)
        return FM_ERR_INVALID_ARG;
    fm_activation_table_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = (uint32_t)sizeof local;
    local.row_count = table->count;
    local.width = table->width;
    return fm__info_write(info, &local, sizeof local);
}

fm_result fm_activation_table_get_row(const fm_activation_table *table, uint32_t row,
                                      const char **out_name, const float **out_values)
{
    if (!table || !out_name || !out_values)
        return FM_ERR_INVALID_ARG;
    if (row >= table->count)
        return FM_ERR_INDEX_RANGE;
    *out_name = table->names[row];
    *out_values = table->values + (size_t)row * table->width;
    return FM_OK;
}

fm_result fm_activation_table_find(const fm_activation_table *table, const char *name,
                                   uint32_t *out_row)
{
    if (!table || !name || !out_row)
        return FM_ERR_INVALID_ARG;
    for (uint32_t r = 0; r < table->count; r++)
        if (strcmp(table->names[r], name) == 0) {
            *out_row = r;
            return FM_OK;
        }
    return FM_ERR_NOT_FOUND;
}
