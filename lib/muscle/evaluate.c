/* Evaluation entry points: check the call, clamp activations, run the kernels in the layer's
 * order, through the kernels the layer chose (kernel.h). Nothing here allocates, locks or
 * writes anything but the caller's buffer. */
#include <math.h>

#include "error.h"
#include "kernel.h"

static float clamp(const fm__muscle *m, float a)
{
    return a < m->min_activation   ? m->min_activation
           : a > m->max_activation ? m->max_activation
                                   : a;
}

fm_result fm_muscles_evaluate_range(const fm_muscles *muscles, const float *activations,
                                    uint32_t activation_count, uint32_t begin, uint32_t end,
                                    float *out, uint32_t stride)
{
    if (!muscles || !out || (activation_count > 0 && !activations))
        return FM_ERR_INVALID_ARG;
    if (activation_count != muscles->count)
        return FM_ERR_INVALID_ARG;
    fm_result buffer = fm__check_buffer(out, stride); /* FM_ERR_BAD_STRIDE, FM_ERR_MISALIGNED */
    if (buffer != FM_OK)
        return buffer;
    if (begin > end || end > muscles->mesh->vertex_count)
        return FM_ERR_INDEX_RANGE;
    for (uint32_t i = 0; i < activation_count; i++)
        if (!isfinite(activations[i]))
            return FM_ERR_NOT_FINITE;

    const fm__kernels *k = &muscles->kernels;
    k->rest(muscles, begin, end, out, stride);
    for (uint32_t j = 0; j < muscles->count; j++) {
        uint32_t i = muscles->order[j];
        const fm__muscle *m = &muscles->muscles[i];
        float t = clamp(m, activations[i]);
        if (t == 0.0f)
            continue; /* zero activation leaves the rest pose exact, and costs nothing */
        if (muscles->mode == FM_COMBINE_ADDITIVE)
            k->additive(muscles, m, t, begin, end, out, stride);
        else
            k->sequential(muscles, m, t, begin, end, out, stride);
    }
    return FM_OK;
}

fm_result fm_muscles_evaluate(const fm_muscles *muscles, const float *activations,
                              uint32_t activation_count, float *out, uint32_t stride)
{
    if (!muscles)
        return FM_ERR_INVALID_ARG;
    return fm_muscles_evaluate_range(muscles, activations, activation_count, 0,
                                     muscles->mesh->vertex_count, out, stride);
}
