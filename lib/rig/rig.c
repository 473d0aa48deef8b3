/* Rigs: a muscle layer with its action units. An action unit is a named, weighted set of the
 * layer's muscles; the rig stores them resolved to muscle indices so a face never looks a name
 * up while it animates. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "muscle.h"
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

/* ---- checking the caller's action units ------------------------------------------------- */

static fm_result fail_unit(fm_error *err, const char *fn, uint32_t i, const char *name,
                           fm_result code, const char *fmt, ...) FM_PRINTF(6, 7);

static fm_result fail_unit(fm_error *err, const char *fn, uint32_t i, const char *name,
                           fm_result code, const char *fmt, ...)
{
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "%s: action_units[%u] '%s'", fn, (unsigned)i, name ? name : "");
    va_list ap;
    va_start(ap, fmt);
    fm__fail_in(err, code, where, fmt, ap);
    va_end(ap);
    return code;
}

/* Checks action unit i (already read into a full-size copy) before anything is built. */
static fm_result check_action_unit(const fm_muscles *layer, const fm_action_unit_desc *d,
                                   uint32_t i, const char *fn, fm_error *err)
{
#define AU_FAIL(code, ...) fail_unit(err, fn, i, d->name, (code), __VA_ARGS__)
    if (!d->name || !d->name[0])
        return AU_FAIL(FM_ERR_INVALID_ARG, "an action unit needs a non-empty name");
    if (d->side < FM_SIDE_BOTH || d->side > FM_SIDE_RIGHT)
        return AU_FAIL(FM_ERR_INVALID_ARG, "side %d is not an fm_side", (int)d->side);
    if (d->channel_count == 0 || !d->muscles || !d->weights)
        return AU_FAIL(FM_ERR_INVALID_ARG,
                       "an action unit needs muscles and weights (got %u channels, muscles %s, "
                       "weights %s)",
                       (unsigned)d->channel_count, d->muscles ? "set" : "NULL",
                       d->weights ? "set" : "NULL");
    if (d->channel_count > FM__CHANNELS_MAX)
        return AU_FAIL(FM_ERR_TOO_LARGE, "%u channels (at most %u)", (unsigned)d->channel_count,
                       FM__CHANNELS_MAX);
    for (uint32_t c = 0; c < d->channel_count; c++) {
        uint32_t m;
        if (!d->muscles[c])
            return AU_FAIL(FM_ERR_INVALID_ARG, "muscles[%u] is NULL", (unsigned)c);
        if (fm_muscles_find(layer, d->muscles[c], &m) != FM_OK)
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

/* The caller's action units read into full-size copies (their struct_size may be smaller or
 * larger than ours), and their names, sorted to find repeats. One scratch block, freed before
 * the create returns. */
typedef struct unit_scratch {
    fm_action_unit_desc *units;
    fm__name_ref *refs;
} unit_scratch;

static void plan_scratch(fm__layout *l, uint32_t n, unit_scratch *s)
{
    FM_LAYOUT_TAKE(l, s->units, n);
    FM_LAYOUT_TAKE(l, s->refs, n);
}

/* Reads and checks every action unit of d into a scratch block (*block, *block_size; NULL for
 * none), which the caller frees, also on failure. */
static fm_result read_action_units(const fm_rig_desc *d, const fm_allocator *a, unit_scratch *s,
                                   void **block, size_t *block_size, const char *fn, fm_error *err)
{
    uint32_t n = d->action_unit_count;
    size_t stride;
    fm_result r = fm__desc_array(err, fn, "desc->action_units", d->action_units, n,
                                 sizeof *s->units, &stride);
    if (r != FM_OK || n == 0)
        return r;
    fm__layout l = fm__layout_sizing();
    plan_scratch(&l, n, s);
    *block = fm__alloc(a, l.size);
    if (!*block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    *block_size = l.size;
    l = fm__layout_over(*block);
    plan_scratch(&l, n, s);
    for (uint32_t i = 0; i < n; i++) {
        char what[64];
        snprintf(what, sizeof what, "desc->action_units[%u]", (unsigned)i);
        fm_action_unit_desc_default(&s->units[i]);
        r = fm__desc_read(err, fn, what, &s->units[i], sizeof s->units[i],
                          fm__desc_at(d->action_units, stride, i));
        if (r == FM_OK)
            r = check_action_unit(d->muscles, &s->units[i], i, fn, err);
        if (r != FM_OK)
            return r;
        s->refs[i].name = s->units[i].name;
        s->refs[i].index = i;
    }
    uint32_t first, second;
    if (fm__sort_names(s->refs, n, &first, &second))
        return fm__fail(err, FM_ERR_DUPLICATE_NAME,
                        "%s: action_units[%u] and [%u] are both named '%s'", fn, (unsigned)first,
                        (unsigned)second, s->units[first].name);
    return FM_OK;
}

/* ---- building the rig ------------------------------------------------------------------- */

/* ---- the vertices whose normal each muscle can change ------------------------------------ */

/* Visits the vertices of every polygon around muscle m's influence, each once (stamp[v] ==
 * mark once visited): counts them, and lists them into out unless it is NULL. */
static uint32_t normal_vertices_of(const fm_mesh *mesh, const fm__muscle *m, uint32_t *stamp,
                                   uint32_t mark, uint32_t *out)
{
    uint32_t n = 0;
    for (uint32_t k = 0; k < m->count; k++) {
        uint32_t v = m->vertices[k];
        for (uint32_t a = mesh->vertex_polygon_first[v]; a < mesh->vertex_polygon_first[v + 1];
             a++) {
            uint32_t p = mesh->vertex_polygons[a];
            for (uint32_t c = mesh->polygon_first[p]; c < mesh->polygon_first[p + 1]; c++) {
                uint32_t w = mesh->indices[c];
                if (stamp[w] == mark)
                    continue;
                stamp[w] = mark;
                if (out)
                    out[n] = w;
                n++;
            }
        }
    }
    return n;
}

static int by_index(const void *a, const void *b)
{
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

/* The total length of every muscle's list (UINT64 so that it cannot wrap), and with rig set,
 * the lists themselves, sorted. stamp: vertex_count scratch entries; pass 0 or 1, so that the
 * second pass needs no clearing. */
static uint64_t normal_lists(const fm_muscles *layer, uint32_t *stamp, int pass, fm_rig *rig)
{
    uint64_t total = 0;
    for (uint32_t i = 0; i < layer->count; i++) {
        uint32_t mark = 1 + i + (uint32_t)pass * layer->count;
        uint32_t *out = rig ? rig->normal_vertices + total : NULL;
        uint32_t n = normal_vertices_of(layer->mesh, &layer->muscles[i], stamp, mark, out);
        if (rig) {
            rig->normal_first[i] = (uint32_t)total;
            if (n > 1)
                qsort(out, n, sizeof *out, by_index);
        }
        total += n;
    }
    if (rig)
        rig->normal_first[layer->count] = (uint32_t)total;
    return total;
}

/* The rig's block: the rig, its action units, then each unit's strings and channels, then the
 * muscles' normal lists. While sizing, rig->action_units is NULL and each unit's arrays are
 * taken into a scratch unit. */
static void plan_rig(fm__layout *l, const fm_action_unit_desc *units, uint32_t n,
                     uint32_t muscle_count, size_t normal_total, fm_rig *rig)
{
    FM_LAYOUT_TAKE(l, rig->normal_first, (size_t)muscle_count + 1);
    FM_LAYOUT_TAKE(l, rig->normal_vertices, normal_total);
    FM_LAYOUT_TAKE(l, rig->action_units, n);
    for (uint32_t i = 0; i < n; i++) {
        const fm_action_unit_desc *d = &units[i];
        fm__action_unit sizing, *u = rig->action_units ? &rig->action_units[i] : &sizing;
        FM_LAYOUT_TAKE(l, u->name, strlen(d->name) + 1);
        FM_LAYOUT_TAKE(l, u->description, (d->description ? strlen(d->description) : 0) + 1);
        FM_LAYOUT_TAKE(l, u->muscles, d->channel_count);
        FM_LAYOUT_TAKE(l, u->muscle_names, d->channel_count);
        FM_LAYOUT_TAKE(l, u->weights, d->channel_count);
    }
}

/* Copies a checked action unit into its place in the rig, its muscles resolved to indices. */
static void fill_action_unit(fm__action_unit *u, const fm_action_unit_desc *d,
                             const fm_muscles *layer)
{
    strcpy(u->name, d->name);
    strcpy(u->description, d->description ? d->description : "");
    u->number = d->number;
    u->side = d->side;
    u->channel_count = d->channel_count;
    for (uint32_t c = 0; c < d->channel_count; c++) {
        fm_muscle_desc built; /* for the layer's copy of the name */
        fm_muscle_desc_default(&built, FM_MUSCLE_LINEAR);
        fm_muscles_find(layer, d->muscles[c], &u->muscles[c]);
        fm_muscles_get_muscle(layer, u->muscles[c], &built, NULL);
        u->muscle_names[c] = built.name;
        u->weights[c] = d->weights[c];
    }
}

/* Lays the rig out in one block and fills it from the checked action units. */
static fm_result build_rig(const fm_rig_desc *d, const fm_action_unit_desc *units,
                           const fm_allocator *a, fm_rig **out, const char *fn, fm_error *err)
{
    uint32_t n = d->action_unit_count;
    const fm_muscles *muscles = d->muscles;
    size_t stamp_size = (size_t)muscles->mesh->vertex_count * sizeof(uint32_t);
    uint32_t *stamp = fm__calloc(a, muscles->mesh->vertex_count, sizeof *stamp);
    if (!stamp)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    uint64_t normal_total = normal_lists(muscles, stamp, 0, NULL);
    fm_rig sizing;
    memset(&sizing, 0, sizeof sizing);
    fm__layout l = fm__layout_sizing();
    fm__layout_take(&l, 1, sizeof sizing);
    plan_rig(&l, units, n, muscles->count, (size_t)normal_total, &sizing);
    void *block = NULL;
    if (!l.overflow && normal_total <= UINT32_MAX)
        block = fm__calloc(a, 1, l.size);
    if (!block) {
        fm__free(a, stamp, stamp_size);
        if (l.overflow || normal_total > UINT32_MAX)
            return fm__fail(err, FM_ERR_TOO_LARGE, "%s: the rig would not fit in memory", fn);
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    }
    size_t size = l.size;
    l = fm__layout_over(block);
    fm_rig *rig = fm__layout_take(&l, 1, sizeof *rig);
    plan_rig(&l, units, n, muscles->count, (size_t)normal_total, rig);
    normal_lists(muscles, stamp, 1, rig);
    fm__free(a, stamp, stamp_size);

    fm_muscles_info layer;
    memset(&layer, 0, sizeof layer);
    layer.struct_size = sizeof layer;
    fm_muscles_get_info(d->muscles, &layer);
    fm_mesh_info mesh;
    memset(&mesh, 0, sizeof mesh);
    mesh.struct_size = sizeof mesh;
    fm_mesh_get_info(layer.mesh, &mesh);
    rig->allocator = *a;
    rig->block_size = size;
    rig->muscles = d->muscles;
    rig->mesh = layer.mesh;
    rig->muscle_count = layer.muscle_count;
    rig->vertex_count = mesh.vertex_count;
    rig->action_unit_count = n;
    for (uint32_t i = 0; i < n; i++)
        fill_action_unit(&rig->action_units[i], &units[i], d->muscles);
    *out = rig;
    return FM_OK;
}

fm_result fm_rig_create(const fm_rig_desc *desc, fm_rig **out, fm_error *err)
{
    return fm__rig_create(desc, NULL, NULL, out, err, "fm_rig_create");
}

fm_result fm__rig_create(const fm_rig_desc *desc, fm_mesh *owned_mesh, fm_muscles *owned_muscles,
                         fm_rig **out, fm_error *err, const char *fn)
{
    if (out)
        *out = NULL;
    if (!out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out must not be NULL", fn);
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    if (!d.muscles)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->muscles must not be NULL: a rig is built over a muscle layer%s",
                        fn, desc ? "" : " (desc is NULL, so it has none)");
    if (d.action_unit_count > FM__ACTION_UNITS_MAX)
        return fm__fail(err, FM_ERR_TOO_LARGE, "%s: %u action units (at most %u)", fn,
                        (unsigned)d.action_unit_count, FM__ACTION_UNITS_MAX);
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);

    unit_scratch s = {NULL, NULL};
    void *scratch = NULL;
    size_t scratch_size = 0;
    r = read_action_units(&d, &a, &s, &scratch, &scratch_size, fn, err);
    if (r == FM_OK)
        r = build_rig(&d, s.units, &a, out, fn, err);
    fm__free(&a, scratch, scratch_size);
    if (r != FM_OK)
        return r;
    (*out)->owned_mesh = owned_mesh;
    (*out)->owned_muscles = owned_muscles;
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
    if (rig->report)
        fm__free(&a, rig->report, rig->report->size);
    fm__free(&a, rig, rig->block_size);
    fm_muscles_destroy(muscles); /* the layer before the mesh it refers to */
    fm_mesh_destroy(mesh);
}

/* ---- queries ---------------------------------------------------------------------------- */

fm_result fm_rig_get_info(const fm_rig *rig, fm_rig_info *info)
{
    if (!rig)
        return FM_ERR_INVALID_ARG;
    fm_rig_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.action_unit_count = rig->action_unit_count;
    local.muscle_count = rig->muscle_count;
    local.vertex_count = rig->vertex_count;
    local.mesh = rig->mesh;
    local.muscles = rig->muscles;
    return fm__info_write(info, &local, sizeof local);
}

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
    fm_action_unit_desc local;
    fm_action_unit_desc_default(&local);
    local.name = u->name;
    local.number = u->number;
    local.side = u->side;
    local.description = u->description;
    local.muscles = u->muscle_names;
    local.weights = u->weights;
    local.channel_count = u->channel_count;
    return fm__info_write(out, &local, sizeof local);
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
