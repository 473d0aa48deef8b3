/* Rigs: a muscle layer with its action units. An action unit is a named, weighted set of the
 * layer's muscles; the rig stores them resolved to muscle indices so a face never looks a name
 * up while it animates. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "names.h"
#include "rig.h"

#define FM__ACTION_UNITS_MAX 4096u
#define FM__CHANNELS_MAX 4096u
/* Bounds every sum a face forms (inputs are at most 1 per action unit and expression, and at
 * most 4096 of each), so a resolved activation is always finite. */
#define FM__CHANNEL_WEIGHT_MAX 1000.0f

void fm_action_unit_desc_default(fm_action_unit_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

void fm_rig_desc_default(fm_rig_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

static const char *muscle_name(const void *muscles, uint32_t i)
{
    return fm_muscles_name((const fm_muscles *)muscles, i);
}

static fm_result fail_unit(fm_error *err, uint32_t i, const char *name, fm_result code,
                           const char *fmt, ...) FM_PRINTF(5, 6);

static fm_result fail_unit(fm_error *err, uint32_t i, const char *name, fm_result code,
                           const char *fmt, ...)
{
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "fm_rig_create: action_units[%u] '%s'", (unsigned)i,
             name ? name : "");
    va_list ap;
    va_start(ap, fmt);
    fm__fail_in(err, code, where, fmt, ap);
    va_end(ap);
    return code;
}

/* Checks action unit i completely before anything is built. */
static fm_result check_action_unit(const fm_muscles *muscles, const fm_action_unit_desc *d,
                                   uint32_t i, fm_error *err)
{
#define AU_FAIL(code, ...) fail_unit(err, i, d->name, (code), __VA_ARGS__)
    if (d->struct_size != sizeof *d)
        return AU_FAIL(FM_ERR_INVALID_ARG,
                       "struct_size is %u, expected %u (call "
                       "fm_action_unit_desc_default)",
                       (unsigned)d->struct_size, (unsigned)sizeof *d);
    if (!d->name || !d->name[0])
        return AU_FAIL(FM_ERR_INVALID_ARG, "an action unit needs a non-empty name");
    if (d->side < FM_SIDE_BOTH || d->side > FM_SIDE_RIGHT)
        return AU_FAIL(FM_ERR_INVALID_ARG, "side %d is not an fm_side", (int)d->side);
    if (d->channel_count == 0 || !d->muscles || !d->weights)
        return AU_FAIL(FM_ERR_INVALID_ARG, "an action unit needs muscles and weights");
    if (d->channel_count > FM__CHANNELS_MAX)
        return AU_FAIL(FM_ERR_TOO_LARGE, "%u channels (at most %u)", (unsigned)d->channel_count,
                       FM__CHANNELS_MAX);
    for (uint32_t c = 0; c < d->channel_count; c++) {
        if (!d->muscles[c])
            return AU_FAIL(FM_ERR_INVALID_ARG, "muscles[%u] is NULL", (unsigned)c);
        uint32_t m = fm__find_name(d->muscles[c], fm_muscles_count(muscles), muscle_name, muscles);
        if (m == UINT32_MAX)
            return AU_FAIL(FM_ERR_NOT_FOUND, "the layer has no muscle '%s'", d->muscles[c]);
        for (uint32_t e = 0; e < c; e++)
            if (strcmp(d->muscles[e], d->muscles[c]) == 0)
                return AU_FAIL(FM_ERR_DUPLICATE_NAME, "muscle '%s' is listed twice", d->muscles[c]);
        if (!isfinite(d->weights[c]))
            return AU_FAIL(FM_ERR_NOT_FINITE, "the weight of '%s' is not finite", d->muscles[c]);
        if (fabsf(d->weights[c]) > FM__CHANNEL_WEIGHT_MAX)
            return AU_FAIL(FM_ERR_RANGE, "the weight of '%s' must be within +-%g (got %g)",
                           d->muscles[c], (double)FM__CHANNEL_WEIGHT_MAX, (double)d->weights[c]);
    }
    return FM_OK;
#undef AU_FAIL
}

fm_result fm_rig_create(const fm_rig_desc *desc, fm_rig **out, fm_error *err)
{
    return fm__rig_create(desc, NULL, NULL, out, err);
}

fm_result fm__rig_create(const fm_rig_desc *desc, fm_mesh *owned_mesh, fm_muscles *owned_muscles,
                         fm_rig **out, fm_error *err)
{
    if (out)
        *out = NULL;
    fm_result checked = fm__check_desc(err, "fm_rig_create", desc, desc ? desc->struct_size : 0,
                                       sizeof *desc, out, "out", "fm_rig_desc_default");
    if (checked != FM_OK)
        return checked;
    if (!desc->muscles)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_rig_create: desc->muscles must not be NULL");
    uint32_t n = desc->action_unit_count;
    if (n > 0 && !desc->action_units)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_rig_create: %u action units but action_units is NULL", (unsigned)n);
    if (n > FM__ACTION_UNITS_MAX)
        return fm__fail(err, FM_ERR_TOO_LARGE, "fm_rig_create: %u action units (at most %u)",
                        (unsigned)n, FM__ACTION_UNITS_MAX);
    for (uint32_t i = 0; i < n; i++) {
        fm_result r = check_action_unit(desc->muscles, &desc->action_units[i], i, err);
        if (r != FM_OK)
            return r;
    }
    fm_allocator a;
    fm__allocator_resolve(desc->allocator, &a);

    /* Repeated names, found by sorting a scratch list of them. */
    fm__name_ref *refs = NULL;
    if (n > 0) {
        refs = fm__alloc(&a, n * sizeof *refs);
        if (!refs)
            return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_rig_create: out of memory");
        for (uint32_t i = 0; i < n; i++) {
            refs[i].name = desc->action_units[i].name;
            refs[i].index = i;
        }
        uint32_t first, second;
        int repeated = fm__sort_names(refs, n, &first, &second);
        fm__free(&a, refs, n * sizeof *refs);
        if (repeated)
            return fm__fail(err, FM_ERR_DUPLICATE_NAME,
                            "fm_rig_create: action_units[%u] and [%u] are both named '%s'",
                            (unsigned)first, (unsigned)second, desc->action_units[first].name);
    }

    fm__layout l = {0, 0};
    fm__layout_reserve(&l, 1, sizeof(fm_rig));
    size_t units = fm__layout_reserve(&l, n, sizeof(fm__action_unit));
    for (uint32_t i = 0; i < n; i++) {
        const fm_action_unit_desc *d = &desc->action_units[i];
        fm__layout_reserve(&l, strlen(d->name) + 1, 1);
        fm__layout_reserve(&l, d->description ? strlen(d->description) + 1 : 1, 1);
        fm__layout_reserve(&l, d->channel_count, sizeof(uint32_t));
        fm__layout_reserve(&l, d->channel_count, sizeof(const char *));
        fm__layout_reserve(&l, d->channel_count, sizeof(float));
    }
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, "fm_rig_create: the rig would not fit in memory");
    unsigned char *block = fm__calloc(&a, 1, l.size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_rig_create: out of memory");

    fm__layout carve = {0, 0};
    fm_rig *rig = FM_CARVE(fm_rig, block, fm__layout_reserve(&carve, 1, sizeof(fm_rig)));
    fm__layout_reserve(&carve, n, sizeof(fm__action_unit));
    rig->allocator = a;
    rig->block_size = l.size;
    rig->muscles = desc->muscles;
    rig->owned_mesh = owned_mesh;
    rig->owned_muscles = owned_muscles;
    rig->action_unit_count = n;
    rig->action_units = FM_CARVE(fm__action_unit, block, units);
    for (uint32_t i = 0; i < n; i++) {
        const fm_action_unit_desc *d = &desc->action_units[i];
        fm__action_unit *u = &rig->action_units[i];
        u->name = FM_CARVE(char, block, fm__layout_reserve(&carve, strlen(d->name) + 1, 1));
        strcpy(u->name, d->name);
        const char *text = d->description ? d->description : "";
        u->description = FM_CARVE(char, block, fm__layout_reserve(&carve, strlen(text) + 1, 1));
        strcpy(u->description, text);
        u->number = d->number;
        u->side = d->side;
        u->channel_count = d->channel_count;
        u->muscles = FM_CARVE(uint32_t, block,
                              fm__layout_reserve(&carve, d->channel_count, sizeof(uint32_t)));
        u->muscle_names =
            FM_CARVE(const char *, block,
                     fm__layout_reserve(&carve, d->channel_count, sizeof(const char *)));
        u->weights =
            FM_CARVE(float, block, fm__layout_reserve(&carve, d->channel_count, sizeof(float)));
        for (uint32_t c = 0; c < d->channel_count; c++) {
            u->muscles[c] = fm__find_name(d->muscles[c], fm_muscles_count(desc->muscles),
                                          muscle_name, desc->muscles);
            u->muscle_names[c] = fm_muscles_name(desc->muscles, u->muscles[c]);
            u->weights[c] = d->weights[c];
        }
    }
    *out = rig;
    fm__ok(err);
    return FM_OK;
}

void fm_rig_destroy(fm_rig *rig)
{
    if (!rig)
        return;
    fm_muscles *muscles = rig->owned_muscles;
    fm_mesh *mesh = rig->owned_mesh;
    fm_allocator a = rig->allocator;
    fm__free(&a, rig, rig->block_size);
    fm_muscles_destroy(muscles); /* the layer before the mesh it refers to */
    fm_mesh_destroy(mesh);
}

const fm_mesh *fm_rig_mesh(const fm_rig *rig) { return rig ? fm_muscles_mesh(rig->muscles) : NULL; }
const fm_muscles *fm_rig_muscles(const fm_rig *rig) { return rig ? rig->muscles : NULL; }
uint32_t fm_rig_action_unit_count(const fm_rig *rig) { return rig ? rig->action_unit_count : 0; }

static const char *unit_name(const void *rig, uint32_t i)
{
    return ((const fm_rig *)rig)->action_units[i].name;
}

fm_result fm_rig_find_action_unit(const fm_rig *rig, const char *name, uint32_t *out_index)
{
    if (!rig || !name || !out_index)
        return FM_ERR_INVALID_ARG;
    uint32_t i = fm__find_name(name, rig->action_unit_count, unit_name, rig);
    if (i == UINT32_MAX)
        return FM_ERR_NOT_FOUND;
    *out_index = i;
    return FM_OK;
}

fm_result fm_rig_find_action_unit_number(const fm_rig *rig, uint32_t number, int32_t side,
                                         uint32_t *out_index)
{
    if (!rig || !out_index || number == 0 || side < FM_SIDE_BOTH || side > FM_SIDE_RIGHT)
        return FM_ERR_INVALID_ARG;
    for (uint32_t i = 0; i < rig->action_unit_count; i++)
        if (rig->action_units[i].number == number && rig->action_units[i].side == side) {
            *out_index = i;
            return FM_OK;
        }
    return FM_ERR_NOT_FOUND;
}

fm_result fm_rig_get_action_unit(const fm_rig *rig, uint32_t index, fm_action_unit_desc *out)
{
    if (!rig || !out)
        return FM_ERR_INVALID_ARG;
    if (index >= rig->action_unit_count)
        return FM_ERR_INDEX_RANGE;
    const fm__action_unit *u = &rig->action_units[index];
    fm_action_unit_desc_default(out);
    out->name = u->name;
    out->number = u->number;
    out->side = u->side;
    out->description = u->description;
    out->muscles = u->muscle_names;
    out->weights = u->weights;
    out->channel_count = u->channel_count;
    return FM_OK;
}

fm_result fm__rig_resolve_units(const fm_rig *rig, const char *const *names, const float *values,
                                uint32_t count, uint32_t *units, const char *where, fm_error *err)
{
    for (uint32_t k = 0; k < count; k++) {
        const char *name = names[k];
        if (!name)
            return fm__fail_where(err, where, FM_ERR_INVALID_ARG, "action_units[%u] is NULL",
                                  (unsigned)k);
        if (fm_rig_find_action_unit(rig, name, &units[k]) != FM_OK)
            return fm__fail_where(err, where, FM_ERR_NOT_FOUND, "the rig has no action unit '%s'",
                                  name);
        for (uint32_t e = 0; e < k; e++)
            if (units[e] == units[k])
                return fm__fail_where(err, where, FM_ERR_DUPLICATE_NAME,
                                      "action unit '%s' is listed twice", name);
        if (!isfinite(values[k]))
            return fm__fail_where(err, where, FM_ERR_NOT_FINITE, "the value of '%s' is not finite",
                                  name);
        if (values[k] < 0.0f || values[k] > 1.0f)
            return fm__fail_where(err, where, FM_ERR_RANGE,
                                  "the value of '%s' must be in [0, 1] (got %g)", name,
                                  (double)values[k]);
    }
    return FM_OK;
}
