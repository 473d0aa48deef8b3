/* The built-in expressions, as weighted FACS action units of the default rig. The emotions
 * follow the action unit combinations usually given for them (Ekman and Friesen's prototypes);
 * the values are this rig's intensities. */
#include <stdio.h>
#include <string.h>

#include "error.h"
#include "expression.h"

typedef struct unit_value {
    const char *unit;
    float value;
} unit_value;

typedef struct builtin_expression {
    const char *name;
    unit_value units[8]; /* up to the first NULL unit */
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

#define BUILTIN_COUNT (sizeof BUILTIN / sizeof BUILTIN[0])
#define UNITS_MAX (sizeof BUILTIN[0].units / sizeof BUILTIN[0].units[0])

uint32_t fm__builtin_expression_count(void) { return (uint32_t)BUILTIN_COUNT; }

/* How many units built-in expression i lists. */
static uint32_t unit_count(size_t i)
{
    uint32_t n = 0;
    while (n < UNITS_MAX && BUILTIN[i].units[n].unit)
        n++;
    return n;
}

/* 1 when unit k of expression i is the first use of its name in the table. */
static int first_use(size_t i, uint32_t k)
{
    const char *name = BUILTIN[i].units[k].unit;
    for (size_t j = 0; j <= i; j++)
        for (uint32_t u = 0; u < (j < i ? unit_count(j) : k); u++)
            if (strcmp(BUILTIN[j].units[u].unit, name) == 0)
                return 0;
    return 1;
}

/* Fails naming every unit of the table the rig lacks, in the table's order, each once, so
 * that one try shows all that a custom rig would need. */
static fm_result check_units(const fm_rig *rig, const char *fn, fm_error *err)
{
    char missing[FM_ERROR_MESSAGE_SIZE] = "";
    size_t used = 0;
    for (size_t i = 0; i < BUILTIN_COUNT; i++)
        for (uint32_t k = 0; k < unit_count(i); k++) {
            const char *name = BUILTIN[i].units[k].unit;
            uint32_t index;
            if (fm_rig_find_action_unit(rig, name, &index) == FM_OK || !first_use(i, k))
                continue;
            int n = snprintf(missing + used, sizeof missing - used, "%s%s", used ? ", " : "", name);
            if (n > 0)
                used += (size_t)n < sizeof missing - used ? (size_t)n : sizeof missing - used - 1;
        }
    if (used == 0)
        return FM_OK;
    return fm__fail(err, FM_ERR_NOT_FOUND,
                    "%s: the built-in expressions need action units this rig lacks: %s (set "
                    "desc->builtin to 0 for an empty set)",
                    fn, missing);
}

fm_result fm__expressions_add_builtin(fm_expressions *set, const char *fn, fm_error *err)
{
    fm_result r = check_units(set->rig, fn, err);
    for (size_t i = 0; r == FM_OK && i < BUILTIN_COUNT; i++) {
        const builtin_expression *b = &BUILTIN[i];
        const char *names[UNITS_MAX];
        float values[UNITS_MAX];
        uint32_t n = unit_count(i);
        for (uint32_t k = 0; k < n; k++) {
            names[k] = b->units[k].unit;
            values[k] = b->units[k].value;
        }
        fm_expression_desc d;
        fm_expression_desc_default(&d);
        d.name = b->name;
        d.action_units = names;
        d.values = values;
        d.count = n;
        char where[FM_ERROR_MESSAGE_SIZE];
        snprintf(where, sizeof where, "%s: built-in expression '%s'", fn, b->name);
        r = fm__expressions_add(set, &d, where, err);
    }
    return r;
}
