/* The scalar reference kernels: plain loops over structure-of-arrays data that compilers
 * auto-vectorise where the access pattern allows (the rest copy); the oracle for any SIMD path. */
#include "formula.h"
#include "muscle.h"

void fm__kernel_rest(const fm_mesh *mesh, uint32_t begin, uint32_t end, float *out, uint32_t stride)
{
    /* The caller's buffer never overlaps the mesh's own arrays. */
    const float *restrict x = mesh->x, *restrict y = mesh->y, *restrict z = mesh->z;
    if (stride == 12) {
        /* Packed xyz: a contiguous store the compiler can vectorise. */
        float *restrict o = out + (size_t)begin * 3;
        for (uint32_t i = begin; i < end; i++, o += 3) {
            o[0] = x[i];
            o[1] = y[i];
            o[2] = z[i];
        }
        return;
    }
    for (uint32_t i = begin; i < end; i++) {
        float *p = fm__at_mut(out, stride, i);
        p[0] = x[i];
        p[1] = y[i];
        p[2] = z[i];
    }
}

void fm__kernel_additive(const fm_mesh *mesh, const fm__muscle *m, float t, uint32_t begin,
                         uint32_t end, float *out, uint32_t stride)
{
    uint32_t k0 = fm__lower_bound(m->vertices, m->count, begin);
    uint32_t k1 = fm__lower_bound(m->vertices, m->count, end);
    const uint32_t *vs = m->vertices;
    if (m->kind == FM_MUSCLE_ROTATION) {
        /* A rotation is not linear in its angle: rotate the rest position and add the offset. */
        for (uint32_t k = k0; k < k1; k++) {
            uint32_t v = vs[k];
            float p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
            fm__rotate(m, m->dx[k] * t * m->angle_per_unit, p);
            float *o = fm__at_mut(out, stride, v);
            o[0] += p[0] - mesh->x[v];
            o[1] += p[1] - mesh->y[v];
            o[2] += p[2] - mesh->z[v];
        }
        return;
    }
    /* Every other kind is linear in t: a sparse blend shape. */
    const float *dx = m->dx, *dy = m->dy, *dz = m->dz;
    for (uint32_t k = k0; k < k1; k++) {
        float *o = fm__at_mut(out, stride, vs[k]);
        o[0] += t * dx[k];
        o[1] += t * dy[k];
        o[2] += t * dz[k];
    }
}

void fm__kernel_sequential(const fm_mesh *mesh, const fm__muscle *m, float t, uint32_t begin,
                           uint32_t end, float *out, uint32_t stride)
{
    (void)mesh;
    uint32_t k0 = fm__lower_bound(m->vertices, m->count, begin);
    uint32_t k1 = fm__lower_bound(m->vertices, m->count, end);
    for (uint32_t k = k0; k < k1; k++) {
        float *o = fm__at_mut(out, stride, m->vertices[k]);
        /* The formula sees the previous muscles' output, as in geoface; the box still bounds
         * what may move. A rotation over a weight group without a box of the caller's turns
         * its group's vertices wherever earlier muscles took them: the group, not the box
         * derived from it, says what belongs to the jaw or the lid. */
        if (!m->box_is_group && !fm__in_box(m, 0.0f, o[0], o[1], o[2]))
            continue;
        if (m->kind == FM_MUSCLE_ROTATION) {
            fm__rotate(m, m->dx[k] * t * m->angle_per_unit, o);
            continue;
        }
        float d[3];
        fm__displacement(m, o[0], o[1], o[2], t * m->dx[k], d);
        o[0] += d[0];
        o[1] += d[1];
        o[2] += d[2];
    }
}
