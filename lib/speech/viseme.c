/* The viseme table over a rig: each of the 15 visemes as a set of the rig's action units, the
 * default shapes written in the default rig's FACS units, and which muscles speech owns. */
#include <stdio.h>
#include <string.h>

#include "block.h"
#include "coarticulation.h"
#include "error.h"
#include "rig.h"
#include "viseme.h"

typedef struct unit_value {
    const char *unit;
    float value;
} unit_value;

typedef struct default_shape {
    unit_value units[5];
} default_shape;

/* In viseme order. Jaw opening (AU26) follows vowel openness, aa > oh > E > ih; lips part
 * (AU25) for every open shape; PP presses the closed lips; FF lifts the upper lip off the
 * lower one, which stays on the lip line where the upper teeth are; rounding is AU18 (pucker)
 * with AU22 (funnel); spreading is AU20. */
static const default_shape DEFAULT_SHAPES[FM_VISEME_COUNT] = {
    /* sil */ {{{NULL, 0}}},
    /* PP  */ {{{"AU24", 0.5f}}},
    /* FF  */ {{{"AU10", 0.6f}}},
    /* TH  */ {{{"AU25", 0.35f}, {"AU26", 0.2f}}},
    /* DD  */ {{{"AU25", 0.3f}, {"AU26", 0.2f}}},
    /* kk  */ {{{"AU25", 0.3f}, {"AU26", 0.25f}}},
    /* CH  */ {{{"AU22", 0.6f}, {"AU25", 0.3f}, {"AU26", 0.15f}}},
    /* SS  */ {{{"AU20", 0.35f}, {"AU25", 0.35f}, {"AU26", 0.08f}}},
    /* nn  */ {{{"AU25", 0.3f}, {"AU26", 0.2f}}},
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

/* Checks the caller's replacement shapes; given[v] receives the index in desc->visemes of the
 * shape replacing viseme v, or UINT32_MAX. */
static fm_result check_given(const fm_phonemes_desc *desc, uint32_t *given, fm_error *err)
{
    static const char fn[] = "fm_phonemes_create";
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++)
        given[v] = UINT32_MAX;
    if (desc->viseme_count > 0 && !desc->visemes)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: %u visemes but visemes is NULL", fn,
                        (unsigned)desc->viseme_count);
    if (desc->viseme_count > FM_VISEME_COUNT)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: %u visemes (there are %u)", fn,
                        (unsigned)desc->viseme_count, FM_VISEME_COUNT);
    for (uint32_t i = 0; i < desc->viseme_count; i++) {
        const fm_viseme_desc *d = &desc->visemes[i];
        if (d->struct_size != sizeof *d)
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "%s: visemes[%u].struct_size is %u, expected %u (call "
                            "fm_viseme_desc_default)",
                            fn, (unsigned)i, (unsigned)d->struct_size, (unsigned)sizeof *d);
        uint32_t v;
        if (!d->name || fm_viseme_find(d->name, &v, NULL) != FM_OK)
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: visemes[%u]: '%s' is not a viseme name",
                            fn, (unsigned)i, d->name ? d->name : "(null)");
        if (given[v] != UINT32_MAX)
            return fm__fail(err, FM_ERR_INVALID_ARG, "%s: viseme '%s' is given twice", fn, d->name);
        if (d->count > 0 && (!d->action_units || !d->values))
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "%s: viseme '%s': %u action units but no names or values", fn, d->name,
                            (unsigned)d->count);
        if (d->count > FM__VISEME_UNITS_MAX)
            return fm__fail(err, FM_ERR_TOO_LARGE, "%s: viseme '%s': %u action units (at most %u)",
                            fn, d->name, (unsigned)d->count, FM__VISEME_UNITS_MAX);
        given[v] = i;
    }
    return FM_OK;
}

/* Writes viseme v's shape, given or default, into dense[] (one value per rig action unit). */
static fm_result resolve_shape(const fm_rig *rig, const fm_phonemes_desc *desc, uint32_t given,
                               uint32_t v, float *dense, fm_error *err)
{
    uint32_t units[FM__VISEME_UNITS_MAX];
    const char *names[5];
    float values[5];
    const char *const *n = names;
    const float *x = values;
    uint32_t count = 0;
    char where[FM_ERROR_MESSAGE_SIZE];
    if (given != UINT32_MAX) {
        const fm_viseme_desc *d = &desc->visemes[given];
        n = d->action_units;
        x = d->values;
        count = d->count;
        snprintf(where, sizeof where, "fm_phonemes_create: viseme '%s'", d->name);
    } else {
        for (const unit_value *u = DEFAULT_SHAPES[v].units; count < 5 && u->unit; u++) {
            names[count] = u->unit;
            values[count++] = u->value;
        }
        snprintf(where, sizeof where, "fm_phonemes_create: viseme '%s' (its default shape)",
                 fm_viseme_name(v));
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

fm_result fm_phonemes_create(const fm_rig *rig, const fm_phonemes_desc *desc, fm_phonemes **out,
                             fm_error *err)
{
    static const char fn[] = "fm_phonemes_create";
    fm_result r = fm__check_desc(err, fn, desc, desc ? desc->struct_size : 0, sizeof *desc, out,
                                 "out", "fm_phonemes_desc_default");
    if (r != FM_OK)
        return r;
    *out = NULL;
    if (!rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: rig must not be NULL", fn);
    uint32_t given[FM_VISEME_COUNT];
    r = check_given(desc, given, err);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(desc->allocator, &a);
    uint32_t au_count = rig->action_unit_count;
    uint32_t muscle_count = fm_muscles_count(rig->muscles);
    size_t dense_size = (size_t)FM_VISEME_COUNT * au_count * sizeof(float);
    float *dense = fm__calloc(&a, 1, dense_size ? dense_size : 1);
    if (!dense)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    for (uint32_t v = 0; v < FM_VISEME_COUNT && r == FM_OK; v++)
        r = resolve_shape(rig, desc, given[v], v, dense + (size_t)v * au_count, err);
    fm_phonemes *ph = NULL;
    if (r != FM_OK)
        goto done;
    /* The speech units: the action units any viseme gives a non-zero value. */
    uint32_t k_count = 0;
    for (uint32_t a_i = 0; a_i < au_count; a_i++)
        k_count += unit_used(dense, au_count, a_i);
    fm__layout l = {0, 0};
    fm__layout_reserve(&l, 1, sizeof(fm_phonemes));
    size_t ounits = fm__layout_reserve(&l, k_count, sizeof(uint32_t));
    size_t oart = fm__layout_reserve(&l, k_count, 1);
    size_t otarget = fm__layout_reserve(&l, (size_t)FM_VISEME_COUNT * k_count, sizeof(float));
    size_t onames = fm__layout_reserve(&l, (size_t)FM_VISEME_COUNT * k_count, sizeof(char *));
    size_t ovalues = fm__layout_reserve(&l, (size_t)FM_VISEME_COUNT * k_count, sizeof(float));
    size_t oowned = fm__layout_reserve(&l, muscle_count, 1);
    unsigned char *block = l.overflow ? NULL : fm__calloc(&a, 1, l.size);
    if (!block) {
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
        goto done;
    }
    ph = FM_CARVE(fm_phonemes, block, 0);
    ph->allocator = a;
    ph->block_size = l.size;
    ph->rig = rig;
    ph->unit_count = k_count;
    ph->units = FM_CARVE(uint32_t, block, ounits);
    ph->articulators = FM_CARVE(uint8_t, block, oart);
    ph->targets = FM_CARVE(float, block, otarget);
    ph->shape_names = FM_CARVE(const char *, block, onames);
    ph->shape_values = FM_CARVE(float, block, ovalues);
    ph->muscle_count = muscle_count;
    ph->owned = FM_CARVE(uint8_t, block, oowned);
    uint32_t k = 0;
    for (uint32_t a_i = 0; a_i < au_count && k < k_count; a_i++) {
        if (!unit_used(dense, au_count, a_i))
            continue;
        const fm__action_unit *u = &rig->action_units[a_i];
        ph->units[k] = a_i;
        ph->articulators[k] = (uint8_t)fm__articulator_of(u->number);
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

const fm_rig *fm_phonemes_rig(const fm_phonemes *phonemes)
{
    return phonemes ? phonemes->rig : NULL;
}

fm_result fm_phonemes_get_viseme(const fm_phonemes *phonemes, uint32_t viseme, fm_viseme_desc *out)
{
    if (!phonemes || !out)
        return FM_ERR_INVALID_ARG;
    if (viseme >= FM_VISEME_COUNT)
        return FM_ERR_INDEX_RANGE;
    fm_viseme_desc_default(out);
    out->name = fm_viseme_name(viseme);
    out->count = phonemes->shape_count[viseme];
    out->action_units = phonemes->shape_names + (size_t)viseme * phonemes->unit_count;
    out->values = phonemes->shape_values + (size_t)viseme * phonemes->unit_count;
    return FM_OK;
}

int32_t fm_phonemes_owns_muscle(const fm_phonemes *phonemes, uint32_t muscle)
{
    return phonemes && muscle < phonemes->muscle_count ? phonemes->owned[muscle] : 0;
}

double fm_phonemes_lookahead(const fm_phonemes *phonemes)
{
    return phonemes ? fm__reach_before() : 0.0;
}
