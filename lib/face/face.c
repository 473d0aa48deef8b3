/* Faces: one animated face over a rig. A face keeps its inputs (expression weights, action unit
 * values, muscle values, ARKit weights) and, after every change, the muscle activations they
 * resolve to, so that evaluating is only the muscle layer's work and may run on several threads
 * at once. */
/* fm_face_set_speech is declared in the header's experimental block. */
#define FM_EXPERIMENTAL

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "arkit.h"
#include "block.h"
#include "error.h"
#include "expression.h"
#include "float_bits.h"
#include "muscle.h"
#include "names.h"
#include "rig.h"
#include "track.h"
#include "viseme.h"

/* An ARKit term the face's rig has: shape `shape` adds value * its weight to unit `unit`. */
typedef struct arkit_use {
    uint32_t shape, unit;
    float value;
} arkit_use;

struct fm_face {
    fm_allocator allocator;
    size_t block_size;
    const fm_rig *rig;
    const fm_expressions *expressions;
    uint32_t muscle_count, unit_count;
    float *muscle_values, *unit_values;
    float *activations; /* resolved and clamped */
    float *unit_totals; /* scratch for resolving */
    /* Speech input: the viseme table it came through (NULL: none), its action unit values
     * and presence, and scratch for the muscle activations the speech units alone give. */
    const fm_phonemes *speech;
    float presence;
    float *speech_units;
    float *speech_muscles;
    /* ARKit input: a weight per shape, and the shapes' terms resolved against the rig once,
     * at creation (the others are skipped). */
    float *arkit_weights;
    uint32_t arkit_use_count;
    arkit_use *arkit_uses;
    /* Idle motion input: its unit values at the time last set (all 0 without one). */
    const fm_idle *idle;
    float *idle_units;
    /* Expression weights live apart: the set may grow after the face was made. */
    uint32_t weight_capacity;
    float *expression_weights;
    /* What a face created without a rig built for itself (else NULL), destroyed with it. */
    fm_rig *owned_rig;
    fm_expressions *owned_expressions;
    fm_phonemes *owned_phonemes;
};

void fm_face_desc_default(fm_face_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

/* The parts of a ready face, built from nothing: the default rig at `detail`, its built-in
 * expressions and the default visemes, all through `allocator`. On failure nothing is left
 * and err says which part failed, under the name of the function the caller called. */
typedef struct ready_parts {
    fm_rig *rig;
    fm_expressions *expressions;
    fm_phonemes *phonemes;
} ready_parts;

static void destroy_parts(ready_parts *p)
{
    fm_phonemes_destroy(p->phonemes);
    fm_expressions_destroy(p->expressions);
    fm_rig_destroy(p->rig);
    p->phonemes = NULL;
    p->expressions = NULL;
    p->rig = NULL;
}

static fm_result build_parts(const char *fn, uint32_t detail, const fm_allocator *allocator,
                             ready_parts *p, fm_error *err)
{
    fm_error inner;
    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    rd.detail = detail;
    rd.mode = FM_COMBINE_ADDITIVE;
    rd.allocator = allocator;
    fm_result r = fm__rig_create_default(&rd, &p->rig, &inner, fn);
    if (r == FM_OK) {
        fm_expressions_desc ed;
        fm_expressions_desc_default(&ed);
        ed.allocator = allocator;
        r = fm__expressions_create(p->rig, &ed, &p->expressions, &inner, fn);
    }
    if (r == FM_OK) {
        fm_phonemes_desc pd;
        fm_phonemes_desc_default(&pd);
        pd.allocator = allocator;
        r = fm__phonemes_create(p->rig, &pd, &p->phonemes, &inner, fn);
    }
    if (r == FM_OK)
        return FM_OK;
    destroy_parts(p);
    return fm__fail_from(err, r, fn, &inner);
}

/* The face's one block: the struct, then its per-muscle and per-unit arrays. Run over a
 * sizing layout (returns `scratch`, sizes only) and then over the block (returns the face
 * placed in it), so sizes and places cannot drift (block.h). */
static fm_face *plan(fm__layout *l, fm_face *scratch, uint32_t muscles, uint32_t units,
                     uint32_t arkit_uses)
{
    fm_face *face = fm__layout_take(l, 1, sizeof *face);
    if (!face)
        face = scratch;
    /* Packed: a face is per-instance state, multiplied by the crowd, and these short arrays
     * are read by scalar loops only. */
    FM_LAYOUT_TAKE_PACKED(l, face->muscle_values, muscles);
    FM_LAYOUT_TAKE_PACKED(l, face->unit_values, units);
    FM_LAYOUT_TAKE_PACKED(l, face->activations, muscles);
    FM_LAYOUT_TAKE_PACKED(l, face->unit_totals, units);
    FM_LAYOUT_TAKE_PACKED(l, face->speech_units, units);
    FM_LAYOUT_TAKE_PACKED(l, face->speech_muscles, muscles);
    FM_LAYOUT_TAKE_PACKED(l, face->idle_units, units);
    FM_LAYOUT_TAKE_PACKED(l, face->arkit_weights, FM_ARKIT_SHAPE_COUNT);
    FM_LAYOUT_TAKE_PACKED(l, face->arkit_uses, arkit_uses);
    return face;
}

/* Resolves ARKit's terms against the rig: fills uses (when not NULL) with the terms whose
 * action unit the rig has, and returns how many there are. */
static uint32_t resolve_arkit(const fm_rig *rig, arkit_use *uses)
{
    uint32_t n = 0;
    for (uint32_t i = 0; i < FM_ARKIT_SHAPE_COUNT; i++) {
        fm_arkit_shape shape = {sizeof shape, 0, NULL, NULL};
        fm_arkit_get_shape(i, &shape);
        for (uint32_t k = 0; k < shape.term_count; k++) {
            uint32_t unit;
            if (fm_rig_find_action_unit(rig, shape.terms[k].action_unit, &unit) != FM_OK)
                continue;
            if (uses)
                uses[n] = (arkit_use){i, unit, shape.terms[k].value};
            n++;
        }
    }
    return n;
}

/* Checks the descriptor's fields against each other. */
static fm_result check_desc(const char *fn, const fm_face_desc *d, fm_error *err)
{
    if (d->reserved != 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->reserved must be 0 (got %u)", fn,
                        (unsigned)d->reserved);
    if (d->detail > 3)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->detail must be 0 (default), 1, 2 or 3 (got %u)", fn,
                        (unsigned)d->detail);
    if (!d->rig && d->expressions)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->expressions is set but desc->rig is NULL: without a rig the "
                        "face builds its own rig and expressions",
                        fn);
    if (d->rig && d->expressions && d->expressions->rig != d->rig)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->expressions belong to another rig than desc->rig", fn);
    return FM_OK;
}

fm_result fm_face_create(const fm_face_desc *desc, fm_face **out, fm_error *err)
{
    static const char fn[] = "fm_face_create";
    if (!out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out must not be NULL", fn);
    *out = NULL;
    fm_face_desc d;
    fm_face_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r == FM_OK)
        r = check_desc(fn, &d, err);
    if (r != FM_OK)
        return r;
    ready_parts parts = {NULL, NULL, NULL};
    if (!d.rig) {
        r = build_parts(fn, d.detail, d.allocator, &parts, err);
        if (r != FM_OK)
            return r;
        d.rig = parts.rig;
        d.expressions = parts.expressions;
    }
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    uint32_t m = d.rig->muscles->count, u = d.rig->action_unit_count;
    uint32_t e = d.expressions ? d.expressions->count : 0;
    uint32_t arkit = resolve_arkit(d.rig, NULL);
    fm_face scratch;
    fm__layout l = fm__layout_sizing();
    plan(&l, &scratch, m, u, arkit);
    unsigned char *block = l.overflow ? NULL : fm__calloc(&a, 1, l.size);
    float *weights = e ? fm__calloc(&a, e, sizeof(float)) : NULL;
    if (!block || (e && !weights)) {
        fm__free(&a, block, l.size);
        fm__free(&a, weights, (size_t)e * sizeof(float));
        destroy_parts(&parts);
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    }
    size_t block_size = l.size;
    l = fm__layout_over(block);
    fm_face *face = plan(&l, NULL, m, u, arkit);
    face->arkit_use_count = resolve_arkit(d.rig, face->arkit_uses);
    face->allocator = a;
    face->block_size = block_size;
    face->rig = d.rig;
    face->expressions = d.expressions;
    face->muscle_count = m;
    face->unit_count = u;
    face->weight_capacity = e;
    face->expression_weights = weights;
    face->owned_rig = parts.rig;
    face->owned_expressions = parts.expressions;
    face->owned_phonemes = parts.phonemes;
    fm_face_reset(face);
    *out = face;
    fm__ok(err);
    return FM_OK;
}

void fm_face_destroy(fm_face *face)
{
    if (!face)
        return;
    fm_allocator a = face->allocator;
    /* The owned parts' pointers live in the block: take them first, then destroy the parts
     * after it, visemes and expressions before the rig they reference. */
    ready_parts parts = {face->owned_rig, face->owned_expressions, face->owned_phonemes};
    fm__free(&a, face->expression_weights, (size_t)face->weight_capacity * sizeof(float));
    fm__free(&a, face, face->block_size);
    destroy_parts(&parts);
}

fm_result fm_face_get_info(const fm_face *face, fm_face_info *info)
{
    if (!face)
        return FM_ERR_INVALID_ARG;
    fm_face_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.vertex_count = face->rig->muscles->mesh->vertex_count;
    local.muscle_count = face->muscle_count;
    local.action_unit_count = face->unit_count;
    local.expression_count = face->expressions ? face->expressions->count : 0;
    local.rig = face->rig;
    local.mesh = face->rig->muscles->mesh;
    local.expressions = face->expressions;
    local.phonemes = face->owned_phonemes;
    return fm__info_write(info, &local, sizeof local);
}

/* Muscle i of the rig's layer, whose activation range the face's inputs must respect. */
static const fm__muscle *range(const fm_face *face, uint32_t i)
{
    return &face->rig->muscles->muscles[i];
}

static float clampf(float v, float lo, float hi) { return v < lo ? lo : (v > hi ? hi : v); }

/* Speech's part of the mixing rule: on the muscles speech owns, blends from what the other
 * inputs gave towards what the speech units alone give, by the speech presence. */
static void mix_speech(fm_face *face)
{
    const fm_phonemes *ph = face->speech;
    if (!ph || face->presence == 0.0f)
        return;
    memset(face->speech_muscles, 0, face->muscle_count * sizeof(float));
    for (uint32_t k = 0; k < ph->unit_count; k++) {
        float v = face->speech_units[ph->units[k]];
        const fm__action_unit *u = &face->rig->action_units[ph->units[k]];
        if (v != 0.0f)
            for (uint32_t c = 0; c < u->channel_count; c++)
                face->speech_muscles[u->muscles[c]] += v * u->weights[c];
    }
    /* Each side within the muscle's range first, so that presence moves a muscle in proportion
     * even when the other inputs drive it past the end of its range. */
    float p = face->presence;
    for (uint32_t i = 0; i < face->muscle_count; i++)
        if (ph->owned[i]) {
            float lo = range(face, i)->min_activation, hi = range(face, i)->max_activation;
            face->activations[i] = (1.0f - p) * clampf(face->activations[i], lo, hi) +
                                   p * clampf(face->speech_muscles[i], lo, hi);
        }
}

/* The lid closers (AU43, AU45, AU46 and their sided forms) take the larger of the idle motion
 * and the other inputs, so that a blink never adds to a closed eye. */
static int lid_closer(const fm_face *face, uint32_t unit)
{
    uint32_t number = face->rig->action_units[unit].number;
    return number == 43 || number == 45 || number == 46;
}

/* Recomputes the activations from the inputs: the mixing rule of the header, in one place. */
static void resolve(fm_face *face)
{
    memcpy(face->unit_totals, face->unit_values, face->unit_count * sizeof(float));
    uint32_t e = face->expressions ? face->expressions->count : 0;
    if (e > face->weight_capacity)
        e = face->weight_capacity; /* the newer expressions are all at weight 0 */
    for (uint32_t i = 0; i < e; i++) {
        float w = face->expression_weights[i];
        const fm__expression *x = face->expressions->items[i];
        if (w != 0.0f)
            for (uint32_t k = 0; k < x->count; k++)
                face->unit_totals[x->units[k]] += w * x->values[k];
    }
    for (uint32_t i = 0; i < face->arkit_use_count; i++) {
        const arkit_use *t = &face->arkit_uses[i];
        float w = face->arkit_weights[t->shape];
        if (w != 0.0f)
            face->unit_totals[t->unit] += w * t->value;
    }
    if (face->idle)
        for (uint32_t a = 0; a < face->unit_count; a++) {
            float v = face->idle_units[a];
            if (v != 0.0f)
                face->unit_totals[a] = lid_closer(face, a) ? fmaxf(face->unit_totals[a], v)
                                                           : face->unit_totals[a] + v;
        }
    memcpy(face->activations, face->muscle_values, face->muscle_count * sizeof(float));
    for (uint32_t a = 0; a < face->unit_count; a++) {
        float v = face->unit_totals[a];
        const fm__action_unit *u = &face->rig->action_units[a];
        if (v != 0.0f)
            for (uint32_t c = 0; c < u->channel_count; c++)
                face->activations[u->muscles[c]] += v * u->weights[c];
    }
    mix_speech(face);
    for (uint32_t i = 0; i < face->muscle_count; i++)
        face->activations[i] = clampf(face->activations[i], range(face, i)->min_activation,
                                      range(face, i)->max_activation);
}

void fm_face_reset(fm_face *face)
{
    if (!face)
        return;
    memset(face->muscle_values, 0, face->muscle_count * sizeof(float));
    memset(face->unit_values, 0, face->unit_count * sizeof(float));
    if (face->weight_capacity)
        memset(face->expression_weights, 0, face->weight_capacity * sizeof(float));
    memset(face->arkit_weights, 0, FM_ARKIT_SHAPE_COUNT * sizeof(float));
    face->speech = NULL;
    face->presence = 0.0f;
    memset(face->speech_units, 0, face->unit_count * sizeof(float));
    face->idle = NULL;
    memset(face->idle_units, 0, face->unit_count * sizeof(float));
    resolve(face);
}

/* Makes room for a weight per expression of the set, which may have grown. */
static fm_result reserve_weights(fm_face *face, const char *fn, fm_error *err)
{
    uint32_t need = face->expressions ? face->expressions->count : 0;
    if (need <= face->weight_capacity)
        return FM_OK;
    float *w = fm__calloc(&face->allocator, need, sizeof(float));
    if (!w)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    if (face->weight_capacity)
        memcpy(w, face->expression_weights, face->weight_capacity * sizeof(float));
    fm__free(&face->allocator, face->expression_weights, face->weight_capacity * sizeof(float));
    face->expression_weights = w;
    face->weight_capacity = need;
    return FM_OK;
}

/* Checks one value against [lo, hi]; what names it in the message. */
static fm_result check_value(const char *fn, const char *what, float v, float lo, float hi,
                             fm_error *err)
{
    if (!isfinite(v))
        return fm__fail(err, FM_ERR_NOT_FINITE, "%s: %s is not finite", fn, what);
    if (v < lo || v > hi)
        return fm__fail(err, FM_ERR_RANGE, "%s: %s must be in [%g, %g] (got %g)", fn, what,
                        (double)lo, (double)hi, (double)v);
    return FM_OK;
}

/* check_value for element i of an array: the name is only formatted for a message, so that
 * the bulk setters cost little per value (an engine sets them every frame). */
static fm_result check_indexed(const char *fn, const char *array, uint32_t i, float v, float lo,
                               float hi, fm_error *err)
{
    if (isfinite(v) && v >= lo && v <= hi)
        return FM_OK;
    char what[64];
    snprintf(what, sizeof what, "%s[%u]", array, (unsigned)i);
    return check_value(fn, what, v, lo, hi, err);
}

/* The single setters' common end: check the value, store it, resolve. */
static fm_result store_one(fm_face *face, const char *fn, const char *name, float *slot,
                           float value, float lo, float hi, fm_error *err)
{
    char what[96];
    snprintf(what, sizeof what, "the value of '%s'", name);
    fm_result r = check_value(fn, what, value, lo, hi, err);
    if (r != FM_OK)
        return r;
    *slot = value;
    resolve(face);
    fm__ok(err);
    return FM_OK;
}

fm_result fm_face_set_expression(fm_face *face, const char *name, float weight, fm_error *err)
{
    static const char fn[] = "fm_face_set_expression";
    if (!face || !name)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face and name must not be NULL", fn);
    if (!face->expressions)
        return fm__fail(err, FM_ERR_NOT_FOUND,
                        "%s: no expression named '%s': the face has no expressions (it was "
                        "created over a rig without fm_face_desc.expressions)",
                        fn, name);
    uint32_t i = fm__find_name(name, face->expressions->count, fm__expression_name,
                               face->expressions);
    if (i == UINT32_MAX)
        return fm__fail(err, FM_ERR_NOT_FOUND, "%s: no expression named '%s'", fn, name);
    /* Room first (growing it changes no input), so that store_one cannot fail after a check. */
    fm_result r = reserve_weights(face, fn, err);
    if (r != FM_OK)
        return r;
    return store_one(face, fn, name, &face->expression_weights[i], weight, 0.0f, 1.0f, err);
}

fm_result fm_face_set_action_unit(fm_face *face, const char *name, float value, fm_error *err)
{
    static const char fn[] = "fm_face_set_action_unit";
    if (!face || !name)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face and name must not be NULL", fn);
    uint32_t i;
    if (fm_rig_find_action_unit(face->rig, name, &i) != FM_OK)
        return fm__fail(err, FM_ERR_NOT_FOUND, "%s: the rig has no action unit '%s'", fn, name);
    return store_one(face, fn, name, &face->unit_values[i], value, 0.0f, 1.0f, err);
}

fm_result fm_face_set_muscle(fm_face *face, const char *name, float value, fm_error *err)
{
    static const char fn[] = "fm_face_set_muscle";
    if (!face || !name)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face and name must not be NULL", fn);
    uint32_t i;
    if (fm_muscles_find(face->rig->muscles, name, &i) != FM_OK)
        return fm__fail(err, FM_ERR_NOT_FOUND, "%s: the rig has no muscle '%s'", fn, name);
    return store_one(face, fn, name, &face->muscle_values[i], value, range(face, i)->min_activation,
                     range(face, i)->max_activation, err);
}

/* The bulk setters: check every value, then copy. Muscle values must lie in each muscle's
 * range (muscles non-zero), the others in [0, 1]. */
static fm_result set_all(fm_face *face, const char *fn, const char *kind, float *dst,
                         uint32_t expected, const float *values, uint32_t count, int muscles,
                         fm_error *err)
{
    if (count != expected)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: count is %u, the face has %u %s", fn,
                        (unsigned)count, (unsigned)expected, kind);
    if (count > 0 && !values)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: values must not be NULL", fn);
    for (uint32_t i = 0; i < count; i++) {
        float lo = muscles ? range(face, i)->min_activation : 0.0f;
        float hi = muscles ? range(face, i)->max_activation : 1.0f;
        fm_result r = check_indexed(fn, "values", i, values[i], lo, hi, err);
        if (r != FM_OK)
            return r;
    }
    if (count)
        memcpy(dst, values, count * sizeof(float));
    resolve(face);
    fm__ok(err);
    return FM_OK;
}

fm_result fm_face_set_expressions(fm_face *face, const float *weights, uint32_t count,
                                  fm_error *err)
{
    static const char fn[] = "fm_face_set_expressions";
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    uint32_t n = face->expressions ? face->expressions->count : 0;
    if (count == n && n > 0) {
        /* Room first: the values are checked by set_all before anything is copied. */
        fm_result r = reserve_weights(face, fn, err);
        if (r != FM_OK)
            return r;
    }
    return set_all(face, fn, "expressions", face->expression_weights, n, weights, count, 0, err);
}

fm_result fm_face_set_action_units(fm_face *face, const float *values, uint32_t count,
                                   fm_error *err)
{
    static const char fn[] = "fm_face_set_action_units";
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    return set_all(face, fn, "action units", face->unit_values, face->unit_count, values, count, 0,
                   err);
}

fm_result fm_face_set_muscles(fm_face *face, const float *values, uint32_t count, fm_error *err)
{
    static const char fn[] = "fm_face_set_muscles";
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    return set_all(face, fn, "muscles", face->muscle_values, face->muscle_count, values, count, 1,
                   err);
}

fm_result fm_face_set_arkit(fm_face *face, const float *weights, uint32_t count, fm_error *err)
{
    static const char fn[] = "fm_face_set_arkit";
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    if (count != FM_ARKIT_SHAPE_COUNT)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: count is %u, ARKit has %u shapes", fn,
                        (unsigned)count, FM_ARKIT_SHAPE_COUNT);
    if (!weights)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: weights must not be NULL", fn);
    for (uint32_t i = 0; i < count; i++) {
        if (isfinite(weights[i]) && weights[i] >= 0.0f && weights[i] <= 1.0f)
            continue;
        char what[64];
        snprintf(what, sizeof what, "weights[%u] (%s)", (unsigned)i, fm__arkit_name(i));
        return check_value(fn, what, weights[i], 0.0f, 1.0f, err);
    }
    memcpy(face->arkit_weights, weights, count * sizeof(float));
    resolve(face);
    fm__ok(err);
    return FM_OK;
}

fm_result fm_face_set_speech(fm_face *face, const fm_phonemes *phonemes, const float *unit_values,
                             uint32_t count, float presence, fm_error *err)
{
    static const char fn[] = "fm_face_set_speech";
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    if (!phonemes) {
        face->speech = NULL;
        face->presence = 0.0f;
        resolve(face);
        fm__ok(err);
        return FM_OK;
    }
    if (phonemes->rig != face->rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: the phonemes belong to another rig", fn);
    if (count != face->unit_count)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: count is %u, the rig has %u action units", fn,
                        (unsigned)count, (unsigned)face->unit_count);
    if (count > 0 && !unit_values)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: unit_values must not be NULL (count is %u)",
                        fn, (unsigned)count);
    fm_result r = check_value(fn, "presence", presence, 0.0f, 1.0f, err);
    for (uint32_t i = 0; i < count && r == FM_OK; i++)
        r = check_indexed(fn, "unit_values", i, unit_values[i], 0.0f, 1.0f, err);
    if (r != FM_OK)
        return r;
    if (count)
        memcpy(face->speech_units, unit_values, count * sizeof(float));
    face->speech = phonemes;
    face->presence = presence;
    resolve(face);
    fm__ok(err);
    return FM_OK;
}

fm_result fm_face_set_track(fm_face *face, const fm_track *track, double time, fm_error *err)
{
    static const char fn[] = "fm_face_set_track";
    if (!face || !track)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face and track must not be NULL", fn);
    if (track->phonemes->rig != face->rig)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: the track belongs to another rig", fn);
    if (!isfinite(time))
        return fm__fail(err, FM_ERR_NOT_FINITE, "%s: time is not finite", fn);
    int keyed = track->key_count > 0;
    if (keyed && !face->expressions)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: the track has expression keys but the face has no expressions (it "
                        "was created over a rig without fm_face_desc.expressions)",
                        fn);
    if (keyed && track->expressions != face->expressions)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: the track's expression keys are over another expression set", fn);
    if (keyed) {
        fm_result r = reserve_weights(face, fn, err);
        if (r != FM_OK)
            return r;
    }
    /* Every argument is checked: neither evaluation can fail now. */
    fm_track_evaluate(track, time, face->speech_units, face->unit_count, &face->presence);
    if (keyed)
        fm_track_evaluate_expressions(track, time, face->expression_weights,
                                      face->expressions->count);
    if (track->frame_count)
        fm_track_evaluate_arkit(track, time, face->arkit_weights, FM_ARKIT_SHAPE_COUNT);
    face->speech = track->phonemes;
    resolve(face);
    fm__ok(err);
    return FM_OK;
}

fm_result fm_face_set_idle(fm_face *face, const fm_idle *idle, double time, fm_error *err)
{
    static const char fn[] = "fm_face_set_idle";
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    if (!idle) {
        face->idle = NULL;
        memset(face->idle_units, 0, face->unit_count * sizeof(float));
        resolve(face);
        fm__ok(err);
        return FM_OK;
    }
    fm_idle_info info = {sizeof info, 0, 0, 0, 0.0, NULL};
    fm_idle_get_info(idle, &info);
    if (info.rig != face->rig)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: the idle generator is over another rig than the face's", fn);
    if (!isfinite(time))
        return fm__fail(err, FM_ERR_NOT_FINITE, "%s: time is not finite", fn);
    fm_idle_evaluate(idle, time, face->idle_units, face->unit_count);
    face->idle = idle;
    resolve(face);
    fm__ok(err);
    return FM_OK;
}

/* ---- gaze ---------------------------------------------------------------------------------- */

/* One eye's gaze rotations: the indices of its eye_yaw and eye_pitch muscles and their
 * rotations as built (pivot, unit axes, radians per unit, activation ranges). */
typedef struct eye {
    uint32_t muscle[2];
    double pivot[3], axis[2][3], per_unit[2], lo[2], hi[2];
} eye;

static int find_eye(const fm_face *face, int side, eye *e)
{
    static const char *const names[2][2] = {{"eye_yaw_l", "eye_pitch_l"},
                                            {"eye_yaw_r", "eye_pitch_r"}};
    for (int k = 0; k < 2; k++) {
        fm_muscle_desc d;
        fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
        if (fm_muscles_find(face->rig->muscles, names[side][k], &e->muscle[k]) != FM_OK ||
            fm_muscles_get_muscle(face->rig->muscles, e->muscle[k], &d, NULL) != FM_OK ||
            d.kind != FM_MUSCLE_ROTATION || d.angle_per_unit == 0.0f)
            return 0;
        for (int i = 0; i < 3; i++) {
            e->axis[k][i] = d.axis[i];
            if (k == 0)
                e->pivot[i] = d.pivot[i];
        }
        e->per_unit[k] = d.angle_per_unit;
        e->lo[k] = d.min_activation;
        e->hi[k] = d.max_activation;
    }
    return 1;
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    out[0] = a[1] * b[2] - a[2] * b[1];
    out[1] = a[2] * b[0] - a[0] * b[2];
    out[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* The unit vector f turned about the unit axis a by angle t (Rodrigues), minus f: the
 * displacement a rotation muscle gives the point f about its pivot. */
static void turn_offset(const double f[3], const double a[3], double t, double out[3])
{
    double c = cos(t), s = sin(t), axf[3];
    cross3(a, f, axf);
    double k = dot3(a, f) * (1.0 - c);
    for (int i = 0; i < 3; i++)
        out[i] = f[i] * c + axf[i] * s + a[i] * k - f[i];
}

/* Where the eye looks with angles t[2]: its forward point (unit length from the pivot) moved by
 * both rotations, their displacements added as the additive layer adds them. */
static void gaze_of(const eye *e, const double forward[3], const double t[2], double out[3])
{
    double d0[3], d1[3];
    turn_offset(forward, e->axis[0], t[0], d0);
    turn_offset(forward, e->axis[1], t[1], d1);
    for (int i = 0; i < 3; i++)
        out[i] = forward[i] + d0[i] + d1[i];
}

/* The two angles (sideways about axis[0], then about axis[1]) of a direction, in the eye's
 * own frame: forward, side = axis[0] x forward, up = axis[1] x forward. */
static void angles_of(const double v[3], const double forward[3], const double side[3],
                      const double up[3], double out[2])
{
    double f = dot3(v, forward), s = dot3(v, side), u = dot3(v, up);
    out[0] = atan2(s, f);
    out[1] = atan2(u, sqrt(f * f + s * s));
}

/* Angles that make the eye look along `want` (a unit vector), by fixed-point steps on the
 * angle error: the two rotations nearly commute for gaze angles, so a few steps settle it. */
static void aim(const eye *e, const double forward[3], const double want[3], double t[2])
{
    double side[3], up[3], goal[2], got[2], v[3];
    cross3(e->axis[0], forward, side);
    cross3(e->axis[1], forward, up);
    angles_of(want, forward, side, up, goal);
    t[0] = goal[0];
    t[1] = goal[1];
    for (int step = 0; step < 30; step++) {
        gaze_of(e, forward, t, v);
        angles_of(v, forward, side, up, got);
        double d0 = goal[0] - got[0], d1 = goal[1] - got[1];
        t[0] += d0;
        t[1] += d1;
        if (fabs(d0) + fabs(d1) < 1e-12)
            break;
    }
}

fm_result fm_face_look_at(fm_face *face, const float *target, int32_t *out_reached,
                          fm_error *err)
{
    static const char fn[] = "fm_face_look_at";
    if (out_reached)
        *out_reached = 0;
    if (!face)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: face must not be NULL", fn);
    eye eyes[2];
    if (!find_eye(face, 0, &eyes[0]) || !find_eye(face, 1, &eyes[1]))
        return fm__fail(err, FM_ERR_UNSUPPORTED,
                        "%s: the rig has no gaze rotations (eye_yaw_l/_r, eye_pitch_l/_r)", fn);
    if (target && !(isfinite(target[0]) && isfinite(target[1]) && isfinite(target[2])))
        return fm__fail(err, FM_ERR_NOT_FINITE, "%s: target is not finite", fn);
    float values[2][2] = {{0.0f, 0.0f}, {0.0f, 0.0f}};
    int32_t reached = 1;
    for (int side = 0; side < 2 && target; side++) {
        const eye *e = &eyes[side];
        /* At rest the eye looks along the normal of its two axes' plane, to the face's front. */
        double forward[3], want[3];
        cross3(e->axis[0], e->axis[1], forward);
        double len = sqrt(dot3(forward, forward)), dist = 0.0;
        for (int i = 0; i < 3; i++) {
            forward[i] /= len;
            want[i] = (double)target[i] - e->pivot[i];
            dist += want[i] * want[i];
        }
        dist = sqrt(dist);
        if (!(dist > 1e-9 * (1.0 + fabs(e->pivot[0]) + fabs(e->pivot[1]) + fabs(e->pivot[2]))))
            return fm__fail(err, FM_ERR_RANGE, "%s: the target is at the %s eye's pivot", fn,
                            side ? "right" : "left");
        for (int i = 0; i < 3; i++)
            want[i] /= dist;
        double t[2];
        aim(e, forward, want, t);
        for (int k = 0; k < 2; k++) {
            double v = t[k] / e->per_unit[k];
            if (v < e->lo[k] || v > e->hi[k] || !isfinite(v))
                reached = 0;
            v = !isfinite(v) ? 0.0 : (v < e->lo[k] ? e->lo[k] : (v > e->hi[k] ? e->hi[k] : v));
            values[side][k] = (float)v;
        }
    }
    for (int side = 0; side < 2; side++)
        for (int k = 0; k < 2; k++)
            face->muscle_values[eyes[side].muscle[k]] = values[side][k];
    resolve(face);
    if (out_reached)
        *out_reached = reached;
    fm__ok(err);
    return FM_OK;
}

fm_result fm_face_get_activations(const fm_face *face, float *out, uint32_t count)
{
    if (!face || (!out && count > 0) || count != face->muscle_count)
        return FM_ERR_INVALID_ARG;
    if (count)
        memcpy(out, face->activations, count * sizeof(float));
    return FM_OK;
}

fm_result fm_face_evaluate(const fm_face *face, float *out, uint32_t stride)
{
    if (!face || !out)
        return FM_ERR_INVALID_ARG;
    fm_result r = fm__check_buffer(out, stride);
    if (r != FM_OK)
        return r;
    return fm_muscles_evaluate(face->rig->muscles, face->activations, face->muscle_count, out,
                               stride);
}

fm_result fm_face_evaluate_range(const fm_face *face, uint32_t begin, uint32_t end, float *out,
                                 uint32_t stride)
{
    if (!face || !out)
        return FM_ERR_INVALID_ARG;
    fm_result r = fm__check_buffer(out, stride);
    if (r != FM_OK)
        return r;
    return fm_muscles_evaluate_range(face->rig->muscles, face->activations, face->muscle_count,
                                     begin, end, out, stride);
}

/* Whether muscle i's normals must be computed: it is active (from rest), or its activation
 * differs from the previous frame's. */
static int moves(const fm_face *face, const float *previous, uint32_t i)
{
    if (!previous)
        return face->activations[i] != 0.0f;
    return fm__float_bits(face->activations[i]) != fm__float_bits(previous[i]);
}

/* The normals after the positions are written. A muscle that does not move (at zero from rest,
 * or at its previous activation) changes no normal, and one that moves changes only the normals
 * of its listed vertices (the rig keeps them), so only those are computed; from rest the others
 * are the rest normals, from a previous frame they are kept. Past a third of the vertex count in
 * listed vertices the whole computation is cheaper than the lists (they overlap and share fewer
 * polygons; measured on the built-in face), and every path gives the same bits. */
static void write_normals(const fm_face *face, const float *previous, const float *positions,
                          uint32_t position_stride, float *normals, uint32_t normal_stride)
{
    const fm_rig *rig = face->rig;
    const fm_mesh *mesh = rig->mesh;
    uint64_t listed = 0;
    for (uint32_t i = 0; i < face->muscle_count; i++)
        if (moves(face, previous, i))
            listed += rig->normal_first[i + 1] - rig->normal_first[i];
    if (3 * listed >= (uint64_t)mesh->vertex_count) {
        fm__mesh_normals(mesh, positions, position_stride, normals, normal_stride);
        return;
    }
    if (!previous)
        fm__mesh_copy_rest_normals(mesh, 0, mesh->vertex_count, normals, normal_stride);
    for (uint32_t i = 0; i < face->muscle_count; i++)
        if (moves(face, previous, i))
            fm__mesh_gather_normals(mesh, positions, position_stride, rig->normal_vertices,
                                    rig->normal_first[i], rig->normal_first[i + 1], normals,
                                    normal_stride);
}

/* Checks the buffers, then writes positions and normals. */
static fm_result evaluate_normals(const fm_face *face, const float *previous, float *positions,
                                  uint32_t position_stride, float *normals, uint32_t normal_stride)
{
    fm_result r = fm__check_buffer(positions, position_stride);
    if (r == FM_OK)
        r = fm__check_buffer(normals, normal_stride);
    if (r == FM_OK)
        r = fm_face_evaluate(face, positions, position_stride);
    if (r == FM_OK)
        write_normals(face, previous, positions, position_stride, normals, normal_stride);
    return r;
}

fm_result fm_face_evaluate_normals(const fm_face *face, float *positions, uint32_t position_stride,
                                   float *normals, uint32_t normal_stride)
{
    if (!face || !positions || !normals)
        return FM_ERR_INVALID_ARG;
    return evaluate_normals(face, NULL, positions, position_stride, normals, normal_stride);
}

fm_result fm_face_update_normals(const fm_face *face, const float *previous, uint32_t count,
                                 float *positions, uint32_t position_stride, float *normals,
                                 uint32_t normal_stride)
{
    if (!face || !positions || !normals || (!previous && count > 0) ||
        count != face->muscle_count)
        return FM_ERR_INVALID_ARG;
    return evaluate_normals(face, previous, positions, position_stride, normals, normal_stride);
}
