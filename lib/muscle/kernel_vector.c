/* The fast kernels, compiled once per instruction set by a file that defines FM__KERNEL_SUFFIX
 * and includes this one (kernel_avx2.c, kernel_avx512.c, kernel_neon.c); the suffix keeps the
 * copies' names apart. They read the layer's fast layout (kernel.h) and do the reference's float
 * operations in the reference's order, so that their frames are bit-identical to it; the
 * including files are compiled with -ffp-contract=off where the target has fused multiply-adds.
 *  - rest copy: one memcpy of the interleaved rest pose for packed xyz, 12 bytes a vertex for
 *    any other stride;
 *  - additive displacements: per run of consecutive vertices, out[3 v0 .. 3 (v0 + n)) +=
 *    t * disp[...] for packed xyz, a loop the compiler vectorises; per vertex otherwise;
 *  - additive rotations: from per-vertex bases, a few multiply-adds a vertex, the sine and
 *    cosine computed again only when the angle differs from the previous vertex's;
 *  - sequential: one loop per muscle kind, no switch per vertex. */
#ifndef FM__KERNEL_SUFFIX
#error "define FM__KERNEL_SUFFIX and include this file (see kernel_avx2.c)"
#endif

#include <string.h>

#include "formula.h"
#include "kernel.h"

#define K(name) FM__KERNEL(name, FM__KERNEL_SUFFIX)

void K(fm__vector_rest_)(const fm_muscles *restrict layer, uint32_t begin, uint32_t end,
                         float *restrict out, uint32_t stride)
{
    const float *restrict rest = layer->rest;
    if (begin >= end)
        return;
    if (stride == 3 * sizeof(float)) {
        memcpy(out + (size_t)begin * 3, rest + (size_t)begin * 3,
               (size_t)(end - begin) * 3 * sizeof(float));
        return;
    }
    for (uint32_t i = begin; i < end; i++)
        memcpy(fm__at_mut(out, stride, i), rest + (size_t)i * 3, 3 * sizeof(float));
}

/* The bits of a float: angles are compared by bits, so that 0 and -0 get their own sines. */
static inline uint32_t bits_of(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

static void additive_rotation(const fm__muscle *restrict m, float t, uint32_t begin, uint32_t end,
                              float *restrict out, uint32_t stride)
{
    const uint32_t *restrict vs = m->vertices;
    const float *restrict weight = m->dx;
    const float *restrict basis = m->basis;
    const float px = m->pivot[0], py = m->pivot[1], pz = m->pivot[2];
    uint32_t k0 = fm__lower_bound(vs, m->count, begin);
    uint32_t k1 = fm__lower_bound(vs, m->count, end);
    float c = 1.0f, s = 0.0f, one_c = 0.0f;
    uint32_t last = 0;
    int have = 0;
    for (uint32_t k = k0; k < k1; k++) {
        float angle = weight[k] * t * m->angle_per_unit;
        uint32_t a = bits_of(angle);
        if (!have || a != last) {
            c = cosf(angle);
            s = sinf(angle);
            one_c = 1.0f - c;
            last = a;
            have = 1;
        }
        const float *restrict e = basis + (size_t)k * 12;
        float *o = fm__at_mut(out, stride, vs[k]);
        float p0 = px + e[0] * c + e[3] * s + e[6] * one_c;
        float p1 = py + e[1] * c + e[4] * s + e[7] * one_c;
        float p2 = pz + e[2] * c + e[5] * s + e[8] * one_c;
        o[0] += p0 - e[9];
        o[1] += p1 - e[10];
        o[2] += p2 - e[11];
    }
}

void K(fm__vector_additive_)(const fm_muscles *restrict layer, const fm__muscle *restrict m,
                             float t, uint32_t begin, uint32_t end, float *restrict out,
                             uint32_t stride)
{
    (void)layer;
    if (m->kind == FM_MUSCLE_ROTATION) {
        additive_rotation(m, t, begin, end, out, stride);
        return;
    }
    const uint32_t *restrict first = m->run_vertex, *restrict entry = m->run_entry;
    uint32_t runs = m->run_count;
    /* Scattered influence (runs of one or two vertices on average, as on a mesh numbered in
     * order of first use): walking runs costs more than it saves, so go vertex by vertex. */
    if (2 * (uint64_t)runs > m->count) {
        const uint32_t *restrict vs = m->vertices;
        const float *restrict d = m->disp;
        uint32_t k1 = fm__lower_bound(vs, m->count, end);
        for (uint32_t k = fm__lower_bound(vs, m->count, begin); k < k1; k++) {
            float *o = fm__at_mut(out, stride, vs[k]);
            o[0] += t * d[3 * (size_t)k];
            o[1] += t * d[3 * (size_t)k + 1];
            o[2] += t * d[3 * (size_t)k + 2];
        }
        return;
    }
    /* The first run that ends after begin: the last starting at or before it, or the next. */
    uint32_t r = begin == 0 ? 0 : fm__lower_bound(first, runs, begin);
    if (r > 0 && first[r - 1] + (entry[r] - entry[r - 1]) > begin)
        r--;
    for (; r < runs && first[r] < end; r++) {
        uint32_t v0 = first[r], k0 = entry[r], n = entry[r + 1] - entry[r];
        if (v0 < begin) {
            k0 += begin - v0;
            n -= begin - v0;
            v0 = begin;
        }
        if (n > end - v0)
            n = end - v0;
        const float *restrict d = m->disp + (size_t)k0 * 3;
        if (stride == 3 * sizeof(float)) {
            float *restrict o = out + (size_t)v0 * 3;
            for (uint32_t i = 0; i < 3 * n; i++)
                o[i] += t * d[i];
            continue;
        }
        for (uint32_t i = 0; i < n; i++) {
            float *o = fm__at_mut(out, stride, v0 + i);
            o[0] += t * d[3 * i];
            o[1] += t * d[3 * i + 1];
            o[2] += t * d[3 * i + 2];
        }
    }
}

/* One sequential loop per kind: `kind_fn` is the kind's displacement from formula.h. */
#define SEQUENTIAL_LOOP(kind_fn)                                                                   \
    for (uint32_t k = k0; k < k1; k++) {                                                           \
        float *o = fm__at_mut(out, stride, vs[k]);                                                 \
        if (boxed && !fm__in_box(m, 0.0f, o[0], o[1], o[2]))                                       \
            continue;                                                                              \
        float d[3];                                                                                \
        kind_fn(m, o[0], o[1], o[2], t * weight[k], d);                                            \
        o[0] += d[0];                                                                              \
        o[1] += d[1];                                                                              \
        o[2] += d[2];                                                                              \
    }

void K(fm__vector_sequential_)(const fm_muscles *restrict layer, const fm__muscle *restrict m,
                               float t, uint32_t begin, uint32_t end, float *restrict out,
                               uint32_t stride)
{
    (void)layer;
    const uint32_t *restrict vs = m->vertices;
    const float *restrict weight = m->dx;
    uint32_t k0 = fm__lower_bound(vs, m->count, begin);
    uint32_t k1 = fm__lower_bound(vs, m->count, end);
    /* As in the reference: the box bounds what may move, but for a rotation over its group. */
    const int boxed = !m->box_is_group;
    switch (m->kind) {
    case FM_MUSCLE_LINEAR: SEQUENTIAL_LOOP(fm__displacement_linear) break;
    case FM_MUSCLE_PINCH: SEQUENTIAL_LOOP(fm__displacement_pinch) break;
    case FM_MUSCLE_SPHINCTER: SEQUENTIAL_LOOP(fm__displacement_sphincter) break;
    case FM_MUSCLE_WATERS: SEQUENTIAL_LOOP(fm__displacement_waters) break;
    case FM_MUSCLE_ROTATION: {
        float c = 1.0f, s = 0.0f;
        uint32_t last = 0;
        int have = 0;
        for (uint32_t k = k0; k < k1; k++) {
            float *o = fm__at_mut(out, stride, vs[k]);
            if (boxed && !fm__in_box(m, 0.0f, o[0], o[1], o[2]))
                continue;
            float angle = weight[k] * t * m->angle_per_unit;
            uint32_t a = bits_of(angle);
            if (!have || a != last) {
                c = cosf(angle);
                s = sinf(angle);
                last = a;
                have = 1;
            }
            fm__rotate_cs(m, c, s, o);
        }
        break;
    }
    default: break;
    }
}
