/* The evaluation kernels a muscle layer runs, chosen once when the layer is built
 * (fm_muscles_create) and kept in the layer: no global state.
 *
 * "scalar" is the reference (kernel_scalar.c), over the mesh's structure-of-arrays rest
 * positions and each muscle's vertex list. The others are kernel_vector.c compiled once per
 * instruction set (kernel_avx2.c, kernel_avx512.c, kernel_neon.c), over the layer's fast layout:
 * an interleaved copy of the rest pose, and per muscle its influence as runs of consecutive
 * vertices with interleaved displacements (additive), or per-vertex rotation bases. They do the
 * same float operations in the same order as the reference (compiled without contraction into
 * fused multiply-adds), so their frames are bit-identical to it, except in sequential mode, where
 * the linear, sphincter and Waters falloffs take their cosine from a polynomial within 2^-24 of
 * cosf (kernel_vector.c states the accuracy; test_kernel_dispatch.c the tolerance). */
#ifndef FM_KERNEL_H
#define FM_KERNEL_H

#include "muscle.h"

/* Declares one instruction set's kernels; FM__KERNEL(name, suffix) names them. */
#define FM__KERNEL_CAT(a, b) a##b
#define FM__KERNEL(name, suffix) FM__KERNEL_CAT(name, suffix)
#define FM__DECLARE_KERNELS(suffix)                                                                \
    void FM__KERNEL(fm__vector_rest_, suffix)(const fm_muscles *restrict layer, uint32_t begin,    \
                                              uint32_t end, float *restrict out,                  \
                                              uint32_t stride);                                   \
    void FM__KERNEL(fm__vector_additive_, suffix)(                                                \
        const fm_muscles *restrict layer, const fm__muscle *restrict m, float t, uint32_t begin,   \
        uint32_t end, float *restrict out, uint32_t stride);                                      \
    void FM__KERNEL(fm__vector_sequential_, suffix)(                                              \
        const fm_muscles *restrict layer, const fm__muscle *restrict m, float t, uint32_t begin,   \
        uint32_t end, float *restrict out, uint32_t stride)

FM__DECLARE_KERNELS(avx2);
FM__DECLARE_KERNELS(avx512);
FM__DECLARE_KERNELS(neon);

/* Chooses the kernels for a new layer: the best this CPU runs, or the scalar reference when the
 * library was built with FM_FORCE_SCALAR or the environment has FM_KERNEL=scalar. */
void fm__kernels_choose(fm__kernels *out);

/* The kernels named `name` ("scalar", "avx2", "avx512", "neon"), when this build has them and
 * this CPU runs them: 1, and *out filled; else 0. For tests that compare every kernel. */
int fm__kernels_find(const char *name, fm__kernels *out);

#endif
