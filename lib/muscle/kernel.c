/* Which kernels a layer runs (kernel.h): the scalar reference behind the common kernel
 * signature, and the choice of the best set the CPU runs. */
#include "kernel.h"

#include <stdlib.h>
#include <string.h>

static void scalar_rest(const fm_muscles *restrict layer, uint32_t begin, uint32_t end,
                        float *restrict out, uint32_t stride)
{
    fm__kernel_rest(layer->mesh, begin, end, out, stride);
}

static void scalar_additive(const fm_muscles *restrict layer, const fm__muscle *restrict m,
                            float t, uint32_t begin, uint32_t end, float *restrict out,
                            uint32_t stride)
{
    fm__kernel_additive(layer->mesh, m, t, begin, end, out, stride);
}

static void scalar_sequential(const fm_muscles *restrict layer, const fm__muscle *restrict m,
                              float t, uint32_t begin, uint32_t end, float *restrict out,
                              uint32_t stride)
{
    fm__kernel_sequential(layer->mesh, m, t, begin, end, out, stride);
}

#define KERNELS(label, suffix)                                                                     \
    {                                                                                              \
        label, 1, FM__KERNEL(fm__vector_rest_, suffix), FM__KERNEL(fm__vector_additive_, suffix), \
            FM__KERNEL(fm__vector_sequential_, suffix)                                             \
    }

/* Every set this build has, best first; the CPU check says which this machine runs. */
typedef struct candidate {
    fm__kernels kernels;
    int (*runs)(void);
} candidate;

#if defined(FM__KERNELS_X86)
static int runs_avx512(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl") &&
           __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx2") &&
           __builtin_cpu_supports("fma");
}
static int runs_avx2(void)
{
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
}
#endif
#if defined(FM__KERNELS_NEON)
static int runs_neon(void) { return 1; } /* part of every AArch64 CPU */
#endif
static int runs_always(void) { return 1; }

static const candidate candidates[] = {
#if defined(FM__KERNELS_X86)
    {KERNELS("avx512", avx512), runs_avx512},
    {KERNELS("avx2", avx2), runs_avx2},
#endif
#if defined(FM__KERNELS_NEON)
    {KERNELS("neon", neon), runs_neon},
#endif
    {{"scalar", 0, scalar_rest, scalar_additive, scalar_sequential}, runs_always},
};

#define CANDIDATES (sizeof candidates / sizeof candidates[0])

int fm__kernels_find(const char *name, fm__kernels *out)
{
    for (size_t i = 0; i < CANDIDATES; i++) {
        if (strcmp(candidates[i].kernels.name, name) == 0 && candidates[i].runs()) {
            *out = candidates[i].kernels;
            return 1;
        }
    }
    return 0;
}

void fm__kernels_choose(fm__kernels *out)
{
    size_t i = 0;
#if defined(FM_FORCE_SCALAR)
    i = CANDIDATES - 1;
#else
    const char *request = getenv("FM_KERNEL");
    if (request && strcmp(request, "scalar") == 0)
        i = CANDIDATES - 1;
#endif
    while (!candidates[i].runs())
        i++;
    *out = candidates[i].kernels;
}
