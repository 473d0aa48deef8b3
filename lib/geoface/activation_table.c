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

fm_result fm__activation_table_create(const fm_allocator *allocator, uint32_t count, uint32_t width,
                                      const char *const *names, const float *values,
                                      fm_activation_table **out, fm_error *err)
{
    if (out)
        *out = NULL;
    if (!out || (count > 0 && (!names || !values)))
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "activation table: out, names and values must not be NULL");
    if (width == 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, "activation table: width must be > 0");
    size_t cells;
    if (fm__mul_size(count, width, &cells) != 0)
        return fm__fail(err, FM_ERR_TOO_LARGE, "activation table: %u rows of %u is too large",
                        (unsigned)count, (unsigned)width);
    for (uint32_t r = 0; r < count; r++)
        if (!names[r] || !names[r][0])
            return fm__fail(err, FM_ERR_INVALID_ARG, "activation table: row %u has no name",
                            (unsigned)r);
    for (size_t i = 0; i < cells; i++)
        if (!isfinite(values[i]))
            return fm__fail(err, FM_ERR_NOT_FINITE,
                            "activation table: row %u value %u is not finite",
                            (unsigned)(i / width), (unsigned)(i % width));

    /* Layout: the struct, the name pointers, the values, then the names' bytes. */
    fm__layout l = {0, 0};
    fm__layout_reserve(&l, 1, sizeof(fm_activation_table));
    size_t onames = fm__layout_reserve(&l, count, sizeof(char *));
    size_t ovalues = fm__layout_reserve(&l, cells, sizeof(float));
    size_t ochars = fm__layout_reserve(&l, 0, 1);
    for (uint32_t r = 0; r < count; r++)
        fm__layout_reserve(&l, strlen(names[r]) + 1, 1);
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, "activation table: the table is too large");

    fm_allocator a;
    fm__allocator_resolve(allocator, &a);
    unsigned char *block = fm__alloc(&a, l.size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "activation table: out of memory (%zu bytes)",
                        l.size);

    fm_activation_table *t = FM_CARVE(fm_activation_table, block, 0);
    t->allocator = a;
    t->block_size = l.size;
    t->count = count;
    t->width = width;
    t->names = FM_CARVE(char *, block, onames);
    t->values = FM_CARVE(float, block, ovalues);
    if (cells)
        memcpy(t->values, values, cells * sizeof(float));
    /* Names are carved in the same order the layout pass reserved them. */
    fm__layout carve = {ochars, 0};
    for (uint32_t r = 0; r < count; r++) {
        size_t n = strlen(names[r]) + 1;
        char *name = FM_CARVE(char, block, fm__layout_reserve(&carve, n, 1));
        memcpy(name, names[r], n);
        t->names[r] = name;
    }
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

uint32_t fm_activation_table_count(const fm_activation_table *table)
{
    return table ? table->count : 0;
}

uint32_t fm_activation_table_width(const fm_activation_table *table)
{
    return table ? table->width : 0;
}

const char *fm_activation_table_name(const fm_activation_table *table, uint32_t row)
{
    return table && row < table->count ? table->names[row] : NULL;
}

const float *fm_activation_table_row(const fm_activation_table *table, uint32_t row)
{
    return table && row < table->count ? table->values + (size_t)row * table->width : NULL;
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
