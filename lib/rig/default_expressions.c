/* The built-in expressions, as weighted FACS action units of the default rig. The emotions
 * follow the action unit combinations usually given for them (Ekman and Friesen's prototypes);
 * the values are this rig's intensities. */
#include "error.h"
#include "expression.h"

typedef struct unit_value {
    const char *unit;
    float value;
} unit_value;

typedef struct builtin_expression {
    const char *name;
    unit_value units[8];
} builtin_expression;

static const builtin_expression BUILTIN[] = {
    {"neutral", {{0, 0}}},
    {"smile", {{"AU12", 1.0f}, {"AU6", 0.4f}}},
    {"frown", {{"AU4", 0.9f}, {"AU15", 0.8f}, {"AU17", 0.5f}}},
    {"horror",
     {{"AU1", 1.0f}, {"AU4", 0.7f}, {"AU5", 1.0f}, {"AU20", 1.0f}, {"AU16", 0.6f}, {"AU27", 0.6f}}},
    {"surprise", {{"AU1", 1.0f}, {"AU2", 1.0f}, {"AU5", 0.8f}, {"AU26", 1.0f}}},
    {"kiss", {{"AU18", 1.0f}, {"AU22", 0.25f}}},
    {"happiness", {{"AU6", 0.8f}, {"AU12", 1.0f}, {"AU25", 0.4f}}},
    {"sadness", {{"AU1", 0.8f}, {"AU4", 0.5f}, {"AU15", 0.8f}, {"AU17", 0.3f}}},
    {"anger", {{"AU4", 1.0f}, {"AU5", 0.6f}, {"AU7", 0.7f}, {"AU23", 0.8f}, {"AU24", 0.5f}}},
    {"fear",
     {{"AU1", 1.0f},
      {"AU2", 0.6f},
      {"AU4", 0.6f},
      {"AU5", 1.0f},
      {"AU7", 0.3f},
      {"AU20", 0.8f},
      {"AU26", 0.6f}}},
    {"disgust", {{"AU9", 1.0f}, {"AU10", 0.6f}, {"AU15", 0.5f}, {"AU17", 0.4f}}},
    {"smirk", {{"AU12L", 1.0f}, {"AU14L", 0.6f}}},
};

fm_result fm_expressions_create_default(const fm_rig *rig, const fm_allocator *allocator,
                                        fm_expressions **out, fm_error *err)
{
    if (out)
        *out = NULL;
    if (!rig || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_expressions_create_default: rig and out must not be NULL");
    fm_expressions *set = NULL;
    fm_result r = fm_expressions_create(rig, allocator, &set, err);
    for (size_t i = 0; r == FM_OK && i < sizeof BUILTIN / sizeof BUILTIN[0]; i++) {
        const builtin_expression *b = &BUILTIN[i];
        const char *names[8];
        float values[8];
        uint32_t n = 0;
        while (n < 8 && b->units[n].unit) {
            names[n] = b->units[n].unit;
            values[n] = b->units[n].value;
            n++;
        }
        fm_expression_desc d;
        fm_expression_desc_default(&d);
        d.name = b->name;
        d.action_units = names;
        d.values = values;
        d.count = n;
        r = fm_expressions_add(set, &d, err);
    }
    if (r != FM_OK) {
        fm_expressions_destroy(set);
        return r;
    }
    *out = set;
    return FM_OK;
}
