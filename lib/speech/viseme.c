/* The viseme table over a rig: each of the 15 visemes as a set of the rig's action units, the
 * default shapes written in the default rig's FACS units, and which muscles speech owns. */
#include <stdio.h>
#include <string.h>

#include "block.h"
#include "coarticulation.h"
#include "error.h"
#include "muscle.h"
#include "rig.h"
#include "viseme.h"

typedef struct unit_value {
    const char *unit;
    float value;
} unit_value;

/* The most units a default shape lists. */
#define DEFAULT_UNITS_MAX 5

typedef struct default_shape {
    unit_value units[DEFAULT_UNITS_MAX];
} default_shape;

/* In viseme order. Jaw opening (AU26) follows vowel openness, aa > oh > E > ih; lips part
 * (AU25) for every open shape; PP presses the closed lips; FF lifts the upper lip off the
 * lower one, which stays on the lip line where the upper teeth are; rounding is AU18 (pucker)
 * with AU22 (funnel); spreading is AU20. The tongue's tip rises to the ridge behind the upper
 * teeth for T, D (DD), N, L (nn) and TH, where it also shows between the teeth (AU19). */
static const default_shape DEFAULT_SHAPES[FM_VISEME_COUNT] = {
    /* sil */ {{{NULL, 0}}},
    /* PP  */ {{{"AU24", 0.5f}}},
    /* FF  */ {{{"AU10", 0.6f}}},
    /* TH  */ {{{"AU25", 0.35f}, {"AU26", 0.2f}, {"AU19", 0.3f}, {"tongue_up", 0.3f}}},
    /* DD  */ {{{"AU25", 0.3f}, {"AU26", 0.2f}, {"tongue_up", 1.0f}}},
    /* kk  */ {{{"AU25", 0.3f}, {"AU26", 0.25f}}},
    /* CH  */ {{{"AU22", 0.6f}, {"AU25", 0.3f}, {"AU26", 0.15f}}},
    /* SS  */ {{{"AU20", 0.35f}, {"AU25", 0.35f}, {"AU26", 0.08f}}},
    /* nn  */ {{{"AU25", 0.3f}, {"AU26", 0.2f}, {"tongue_up", 0.9f}}},
    /* RR  */ {{{"AU18", 0.35f}, {"AU22", 0.35f}, {"AU25", 0.2f}, {"AU26", 0.15f}}},
    /* aa  */ {{{"AU25", 0.6f}, {"AU26", 1.0f}}},
    /* E   */ {{{"AU20", 0.3f}, {"AU25", 0.5f}, {"AU26", 0.6f}}},
    /* ih  */ {{{"AU20", 0.45f}, {"AU25", 0.4f}, {"AU26", 0.3f}}},
    /* oh  */ {{{"AU18", 0.35f}, {"AU22", 0.55f}, {"AU25", 0.4f}, {"AU26", 0.7f}}},
    /* ou  */ {{{"AU18", 0.8f}, {"AU22", 0.4f}, {"AU25", 0.2f}, {"AU26", 0.25f}}},
};

void fm_viseme_desc_default(fm_viseme_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

void fm_phonemes_desc_default(fm_phonemes_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

/* Reads the caller's replacement shapes into given[] (each a full descriptor, fields past the
 * caller's struct_size at their defaults); slot[v] receives the index in given[] of the shape
 * replacing viseme v, or UINT32_MAX. */
static fm_result read_given(const fm_phonemes_desc *desc, fm_viseme_desc *given, uint32_t *slot,
                            const char *fn, fm_error *err)
{
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++)
        slot[v] = UINT32_MAX;
    if (desc->viseme_count > FM_VISEME_COUNT)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->viseme_count is %u, but there are only %u visemes", fn,
                        (unsigned)desc->viseme_count, FM_VISEME_COUNT);
    size_t stride;
    fm_result r = fm__desc_array(err, fn, "desc->visemes", desc->visemes, desc->viseme_count,
                                 sizeof(fm_viseme_desc), &stride);
    if (r != FM_OK)
        return r;
    for (uint32_t i = 0; i < desc->viseme_count; i++) {
        char what[48];
        snprintf(what, sizeof what, "desc->visemes[%u]", (unsigned)i);
        fm_viseme_desc *d = &given[i];
        fm_viseme_desc_default(d);
        r = fm__desc_read(err, fn, what, d, sizeof *d, fm__desc_at(desc->visemes, stride, i));
        if (r != FM_OK)
            return r;
        uint32_t v;
        if (!d->name || fm_viseme_find(d->name, &v, NULL) != FM_OK)
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: %s: '%s' is not a viseme name", fn, what,
                            d->name ? d->name : "(null)");
        if (slot[v] != UINT32_MAX)
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: viseme '%s' is given twice", fn, d->name);
        if (d->count > 0 && (!d->action_units || !d->values))
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "%s: viseme '%s': %u action units but no names or values", fn, d->name,
                            (unsigned)d->count);
        if (d->count > FM__VISEME_UNITS_MAX)
            return fm__fail(err, FM_ERR_TOO_LARGE, "%s: viseme '%s': %u action units (at most %u)",
                            fn, d->name, (unsigned)d->count, FM__VISEME_UNITS_MAX);
        slot[v] = i;
    }
    return FM_OK;
}

/* The default shapes' tongue units, which only rigs of a mesh with a tongue have. */
static int tongue_unit(const char *name)
{
    return strcmp(name, "AU19") == 0 || strcmp(name, "tongue_up") == 0;
}

/* Writes viseme v's shape, given (d) or default (d NULL), into dense[] (one value per rig
 * action unit). */
static fm_result resolve_shape(const fm_rig *rig, const fm_viseme_desc *d, uint32_t v, float *dense,
                               const char *fn, fm_error *err)
{
    uint32_t units[FM__VISEME_UNITS_MAX];
    const char *names[DEFAULT_UNITS_MAX];
    float values[DEFAULT_UNITS_MAX];
    const char *const *n = names;
    const float *x = values;
    uint32_t count = 0;
    char where[FM_ERROR_MESSAGE_SIZE];
    if (d) {
        n = d->action_units;
        x = d->values;
        count = d->count;
        snprintf(where, sizeof where, "%s: viseme '%s'", fn, d->name);
    } else {
        for (const unit_value *u = DEFAULT_SHAPES[v].units; count < DEFAULT_UNITS_MAX && u->unit;
             u++) {
            uint32_t found;
            if (tongue_unit(u->unit) && fm_rig_find_action_unit(rig, u->unit, &found) != FM_OK)
                continue; /* a rig of a mesh without a tongue */
            names[count] = u->unit;
            values[count++] = u->value;
        }
        snprintf(where, sizeof where, "%s: viseme '%s' (its default shape)", fn, fm_viseme_name(v));
    }
    fm_result r = fm__rig_resolve_units(rig, n, x, count, units, where, err);
    if (r != FM_OK)
        return r;
    for (uint32_t k = 0; k < count; k++)
        dense[units[k]] = x[k];
    return FM_OK;
}

/* 1 when some viseme of the dense table (one row of au_count values per viseme) gives action
 * unit a_i a non-zero value. */
static int unit_used(const float *dense, uint32_t au_count, uint32_t a_i)
{
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++)
        if (dense[(size_t)v * au_count + a_i] != 0.0f)
            return 1;
    return 0;
}

/* The table's one block: the struct, then its arrays for k_count speech units over
 * muscle_count muscles. Run over a sizing layout (returns `scratch`, sizes only) and then over
 * the block (returns the table placed in it), so sizes and places cannot drift (block.h). */
static fm_phonemes *plan(fm__layout *l, fm_phonemes *scratch, uint32_t k_count,
                         uint32_t muscle_count)
{
    fm_phonemes *ph = fm__layout_take(l, 1, sizeof *ph);
    if (!ph)
        ph = scratch;
    size_t shapes = (size_t)FM_VISEME_COUNT * k_count;
    FM_LAYOUT_TAKE(l, ph->units, k_count);
    FM_LAYOUT_TAKE(l, ph->articulators, k_count);
    FM_LAYOUT_TAKE(l, ph->targets, shapes);
    FM_LAYOUT_TAKE(l, ph->shape_names, shapes);
    FM_LAYOUT_TAKE(l, ph->shape_values, shapes);
    FM_LAYOUT_TAKE(l, ph->owned, muscle_count);
    return ph;
}

/* Fills the table from the dense shapes: the speech units, their targets, the shapes as
 * fm_phonemes_get_viseme reports them, and the muscles speech owns. */
static void fill(fm_phonemes *ph, const fm_rig *rig, const float *dense)
{
    uint32_t au_count = rig->action_unit_count, k_count = ph->unit_count, k = 0;
    for (uint32_t a_i = 0; a_i < au_count && k < k_count; a_i++) {
        if (!unit_used(dense, au_count, a_i))
            continue;
        const fm__action_unit *u = &rig->action_units[a_i];
        ph->units[k] = a_i;
        ph->articulators[k] = (uint8_t)fm__articulator_of(u->number, u->name);
        for (uint32_t c = 0; c < u->channel_count; c++)
            if (u->weights[c] != 0.0f)
                ph->owned[u->muscles[c]] = 1;
        for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
            float x = dense[(size_t)v * au_count + a_i];
            ph->targets[(size_t)v * k_count + k] = x;
            if (x != 0.0f) {
                uint32_t j = ph->shape_count[v]++;
                ph->shape_names[(size_t)v * k_count + j] = u->name;
                ph->shape_values[(size_t)v * k_count + j] = x;
            }
        }
        k++;
    }
}

fm_result fm_phonemes_create(const fm_rig *rig, const fm_phonemes_desc *desc, fm_phonemes **out,
                             fm_error *err)
{
    return fm__phonemes_create(rig, desc, out, err, "fm_phonemes_create");
}

fm_result fm__phonemes_create(const fm_rig *rig, const fm_phonemes_desc *desc, fm_phonemes **out,
                              fm_error *err, const char *fn)
{
    if (!out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out must not be NULL", fn);
    *out = NULL;
    if (!rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: rig must not be NULL", fn);
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    fm_viseme_desc given[FM_VISEME_COUNT];
    uint32_t slot[FM_VISEME_COUNT];
    r = read_given(&d, given, slot, fn, err);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    uint32_t au_count = rig->action_unit_count;
    uint32_t muscle_count = rig->muscles->count;
    size_t dense_size = (size_t)FM_VISEME_COUNT * au_count * sizeof(float);
    float *dense = fm__calloc(&a, 1, dense_size ? dense_size : 1);
    if (!dense)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    for (uint32_t v = 0; v < FM_VISEME_COUNT && r == FM_OK; v++)
        r = resolve_shape(rig, slot[v] == UINT32_MAX ? NULL : &given[slot[v]], v,
                          dense + (size_t)v * au_count, fn, err);
    if (r != FM_OK)
        goto done;
    /* The speech units: the action units any viseme gives a non-zero value. */
    uint32_t k_count = 0;
    for (uint32_t a_i = 0; a_i < au_count; a_i++)
        k_count += (uint32_t)unit_used(dense, au_count, a_i);
    fm_phonemes scratch;
    fm__layout l = fm__layout_sizing();
    plan(&l, &scratch, k_count, muscle_count);
    unsigned char *block = l.overflow ? NULL : fm__calloc(&a, 1, l.size);
    if (!block) {
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
        goto done;
    }
    size_t block_size = l.size;
    l = fm__layout_over(block);
    fm_phonemes *ph = plan(&l, NULL, k_count, muscle_count);
    ph->allocator = a;
    ph->block_size = block_size;
    ph->rig = rig;
    ph->unit_count = k_count;
    ph->muscle_count = muscle_count;
    fill(ph, rig, dense);
    *out = ph;
    fm__ok(err);
done:
    fm__free(&a, dense, dense_size ? dense_size : 1);
    return r;
}

void fm_phonemes_destroy(fm_phonemes *phonemes)
{
    if (!phonemes)
        return;
    fm_allocator a = phonemes->allocator;
    fm__free(&a, phonemes, phonemes->block_size);
}

fm_result fm_phonemes_get_info(const fm_phonemes *phonemes, fm_phonemes_info *info)
{
    if (!phonemes)
        return FM_ERR_INVALID_ARG;
    fm_phonemes_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.rig = phonemes->rig;
    local.lookahead = fm__reach_before();
    return fm__info_write(info, &local, sizeof local);
}

fm_result fm_phonemes_get_viseme(const fm_phonemes *phonemes, uint32_t viseme, fm_viseme_desc *out)
{
    if (!phonemes || !out)
        return FM_ERR_INVALID_ARG;
    if (viseme >= FM_VISEME_COUNT)
        return FM_ERR_INDEX_RANGE;
    fm_viseme_desc local;
    fm_viseme_desc_default(&local);
    local.name = fm_viseme_name(viseme);
    local.count = phonemes->shape_count[viseme];
    local.action_units = phonemes->shape_names + (size_t)viseme * phonemes->unit_count;
    local.values = phonemes->shape_values + (size_t)viseme * phonemes->unit_count;
    return fm__info_write(out, &local, sizeof local);
}

fm_result fm_phonemes_owns_muscle(const fm_phonemes *phonemes, uint32_t muscle, int32_t *out_owned)
{
    if (!phonemes || !out_owned)
        return FM_ERR_INVALID_ARG;
    if (muscle >= phonemes->muscle_count)
        return FM_ERR_INDEX_RANGE;
    *out_owned = phonemes->owned[muscle];
    return FM_OK;
}
