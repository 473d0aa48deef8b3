/* Muscle layer: validates the muscle descriptors, finds each muscle's influence over the mesh
 * and precomputes its per-vertex displacements, once; evaluation lives in kernel_scalar.c. */
#include "muscle.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "formula.h"
#include "names.h"

void fm_muscle_desc_default(fm_muscle_desc *desc, int32_t kind)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
    desc->kind = kind;
    desc->radius = 1.0f;
    desc->gain[0] = desc->gain[1] = desc->gain[2] = 1.0f;
    desc->axis[0] = 1.0f;
    desc->fall_end = 1.0f;
    desc->zone_degrees = 45.0f;
    desc->min_activation = 0.0f;
    desc->max_activation = 1.0f;
}

void fm_muscles_desc_default(fm_muscles_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
    desc->mode = FM_COMBINE_ADDITIVE;
}

/* ---- validation ------------------------------------------------------------------------- */

typedef struct checker {
    fm_error *err;
    uint32_t index;
    const char *name;
} checker;

#define CHECK_FAIL(c, code, ...) fail_muscle((c), (code), __VA_ARGS__)

static fm_result fail_muscle(const checker *c, fm_result code, const char *fmt, ...)
    FM_PRINTF(3, 4);

static fm_result fail_muscle(const checker *c, fm_result code, const char *fmt, ...)
{
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "fm_muscles_create: muscles[%u] '%s'", (unsigned)c->index,
             c->name ? c->name : "");
    va_list ap;
    va_start(ap, fmt);
    fm__fail_in(c->err, code, where, fmt, ap);
    va_end(ap);
    return code;
}

static fm_result check_finite(const checker *c, const char *field, const float *v, int n)
{
    for (int i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return CHECK_FAIL(c, FM_ERR_NOT_FINITE, "%s is not finite", field);
    return FM_OK;
}

static int kind_uses_radius(const fm_muscle_desc *d)
{
    return d->kind == FM_MUSCLE_LINEAR || d->kind == FM_MUSCLE_PINCH ||
           d->kind == FM_MUSCLE_SPHINCTER || (d->kind == FM_MUSCLE_ROTATION && !d->weight_group);
}

static fm_result check_muscle(const fm_mesh *mesh, const fm_muscle_desc *d, checker *c)
{
    if (d->struct_size != sizeof *d)
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG,
                          "struct_size is %u, expected %u (call fm_muscle_desc_default)",
                          (unsigned)d->struct_size, (unsigned)sizeof *d);
    if (!d->name || !d->name[0])
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "a muscle needs a non-empty name");
    if (d->kind < FM_MUSCLE_LINEAR || d->kind > FM_MUSCLE_ROTATION)
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "kind %d is not an fm_muscle_kind", (int)d->kind);
    if (d->flags & ~FM_MUSCLE_HAS_BOX)
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "unknown flags 0x%x", (unsigned)d->flags);
    if (d->side < FM_SIDE_BOTH || d->side > FM_SIDE_RIGHT)
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "side %d is not an fm_side", (int)d->side);

    fm_result r = FM_OK;
    const struct {
        const char *name;
        const float *v;
        int n;
    } fields[] = {{"origin", d->origin, 3},
                  {"target", d->target, 3},
                  {"radius", &d->radius, 1},
                  {"gain", d->gain, 3},
                  {"fall_start", &d->fall_start, 1},
                  {"fall_end", &d->fall_end, 1},
                  {"zone_degrees", &d->zone_degrees, 1},
                  {"pivot", d->pivot, 3},
                  {"axis", d->axis, 3},
                  {"angle_per_unit", &d->angle_per_unit, 1},
                  {"box_min", d->box_min, 3},
                  {"box_max", d->box_max, 3},
                  {"min_activation", &d->min_activation, 1},
                  {"max_activation", &d->max_activation, 1},
                  {"side_plane_x", &d->side_plane_x, 1}};
    for (size_t f = 0; f < sizeof fields / sizeof fields[0] && r == FM_OK; f++)
        r = check_finite(c, fields[f].name, fields[f].v, fields[f].n);
    if (r != FM_OK)
        return r;

    if (kind_uses_radius(d) && !(d->radius > 0.0f))
        return CHECK_FAIL(c, FM_ERR_RANGE, "radius must be > 0 (got %g)", (double)d->radius);
    if (d->min_activation > d->max_activation)
        return CHECK_FAIL(c, FM_ERR_RANGE, "min_activation %g is above max_activation %g",
                          (double)d->min_activation, (double)d->max_activation);
    if (d->flags & FM_MUSCLE_HAS_BOX)
        for (int i = 0; i < 3; i++)
            if (d->box_min[i] > d->box_max[i])
                return CHECK_FAIL(c, FM_ERR_RANGE, "box_min.%c %g is above box_max.%c %g", "xyz"[i],
                                  (double)d -> box_min[i], "xyz"[i], (double)d -> box_max[i]);
    if (d->kind == FM_MUSCLE_WATERS) {
        if (!(d->fall_start >= 0.0f && d->fall_end > d->fall_start))
            return CHECK_FAIL(
                c, FM_ERR_RANGE,
                "fall_start and fall_end need 0 <= fall_start < fall_end (got %g, %g)",
                (double)d->fall_start, (double)d->fall_end);
        if (!(d->zone_degrees > 0.0f && d->zone_degrees < 90.0f))
            return CHECK_FAIL(c, FM_ERR_RANGE, "zone_degrees must be in (0, 90) (got %g)",
                              (double)d->zone_degrees);
    }
    if (d->kind == FM_MUSCLE_ROTATION) {
        double len = sqrt((double)d->axis[0] * d->axis[0] + (double)d->axis[1] * d->axis[1] +
                          (double)d->axis[2] * d->axis[2]);
        if (!(len > 0.0))
            return CHECK_FAIL(c, FM_ERR_RANGE, "axis must not be zero");
    }
    uint32_t g;
    if (d->weight_group && fm_mesh_find_group(mesh, d->weight_group, &g) != FM_OK)
        return CHECK_FAIL(c, FM_ERR_NOT_FOUND, "the mesh has no vertex group '%s'",
                          d->weight_group);
    return FM_OK;
}

/* ---- influence -------------------------------------------------------------------------- */

/* Fills the derived parameters of m from its descriptor (names and arrays are set later). */
static void prepare(const fm_mesh *mesh, const fm_muscle_desc *d, fm__muscle *m)
{
    memset(m, 0, sizeof *m);
    m->kind = d->kind;
    m->desc = *d;
    for (int i = 0; i < 3; i++) {
        m->origin[i] = d->origin[i];
        m->target[i] = d->target[i];
        m->gain[i] = d->gain[i];
        m->pivot[i] = d->pivot[i];
    }
    m->radius = d->radius;
    m->fall_start = d->fall_start;
    m->fall_end = d->fall_end;
    m->angle_per_unit = d->angle_per_unit;
    m->min_activation = d->min_activation;
    m->max_activation = d->max_activation;
    if (d->kind == FM_MUSCLE_WATERS) {
        for (int i = 0; i < 3; i++)
            m->dir[i] = d->origin[i] - d->target[i];
        m->dir_length =
            sqrtf(m->dir[0] * m->dir[0] + m->dir[1] * m->dir[1] + m->dir[2] * m->dir[2]);
        m->cos_zone = (float)cos((double)d->zone_degrees * 3.14159265358979323846 / 180.0);
    } else {
        for (int i = 0; i < 3; i++)
            m->dir[i] = d->target[i] - d->origin[i];
    }
    double len = sqrt((double)d->axis[0] * d->axis[0] + (double)d->axis[1] * d->axis[1] +
                      (double)d->axis[2] * d->axis[2]);
    for (int i = 0; i < 3; i++)
        m->axis[i] = len > 0.0 ? (float)(d->axis[i] / len) : 0.0f;

    /* The box: the caller's, or that of the sphere of influence (for a weight group, the
     * group's own extent). */
    if (d->flags & FM_MUSCLE_HAS_BOX) {
        for (int i = 0; i < 3; i++) {
            m->box_min[i] = d->box_min[i];
            m->box_max[i] = d->box_max[i];
        }
    } else if (d->kind == FM_MUSCLE_ROTATION && d->weight_group) {
        m->box_is_group = 1;
        uint32_t g = 0;
        fm_mesh_find_group(mesh, d->weight_group, &g);
        const fm__group *grp = &mesh->groups[g];
        for (int i = 0; i < 3; i++) {
            m->box_min[i] = grp->count ? INFINITY : 0.0f;
            m->box_max[i] = grp->count ? -INFINITY : 0.0f;
        }
        for (uint32_t k = 0; k < grp->count; k++) {
            uint32_t v = grp->vertices[k];
            const float p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
            for (int i = 0; i < 3; i++) {
                m->box_min[i] = fminf(m->box_min[i], p[i]);
                m->box_max[i] = fmaxf(m->box_max[i], p[i]);
            }
        }
    } else {
        const float *centre = d->kind == FM_MUSCLE_WATERS ? d->target : d->origin;
        float reach = d->kind == FM_MUSCLE_WATERS ? d->fall_end : d->radius;
        for (int i = 0; i < 3; i++) {
            m->box_min[i] = centre[i] - reach;
            m->box_max[i] = centre[i] + reach;
        }
    }
    m->desc.flags |= FM_MUSCLE_HAS_BOX;
    for (int i = 0; i < 3; i++) {
        m->desc.box_min[i] = m->box_min[i];
        m->desc.box_max[i] = m->box_max[i];
        m->desc.axis[i] = d->kind == FM_MUSCLE_ROTATION ? m->axis[i] : d->axis[i];
    }
}

static float largest_magnitude(float a, float b) { return fmaxf(fabsf(a), fabsf(b)); }

/* An upper bound on how far one application of muscle m can move any point that lies in its
 * box, at any activation in its range. Sequential mode adds up these bounds over the muscles
 * before m to know how far from its box a vertex may start and still be pushed into it. */
static double move_bound(const fm__muscle *m)
{
    double t = largest_magnitude(m->min_activation, m->max_activation);
    double dir = sqrt((double)m->dir[0] * m->dir[0] + (double)m->dir[1] * m->dir[1] +
                      (double)m->dir[2] * m->dir[2]);
    switch (m->kind) {
    case FM_MUSCLE_LINEAR: /* w <= 1 */ return dir * t;
    case FM_MUSCLE_PINCH: /* |Pd - P| < |Pd - Po| + R and 1 / (d + 1) <= 1 */
        return (dir + m->radius) * t;
    case FM_MUSCLE_SPHINCTER: {
        double k = fmax(fabs(m->gain[0]), fmax(fabs(m->gain[1]), fabs(m->gain[2])));
        return k * (dir + m->radius) * t;
    }
    case FM_MUSCLE_WATERS: /* |vb| <= fall_end, |1 - cosa / cos(zone)| <= 1 / cos(zone) - 1 */
        return m->fall_end * t * (1.0 / m->cos_zone - 1.0);
    case FM_MUSCLE_ROTATION: { /* a chord: |P' - P| <= |P - pivot| min(angle, 2) */
        double far = 0.0;
        for (int corner = 0; corner < 8; corner++) {
            double d2 = 0.0;
            for (int i = 0; i < 3; i++) {
                double c = (corner >> i) & 1 ? m->box_max[i] : m->box_min[i];
                d2 += (c - m->pivot[i]) * (c - m->pivot[i]);
            }
            far = fmax(far, sqrt(d2));
        }
        return far * fmin(t * fabs(m->angle_per_unit), 2.0);
    }
    default: return 0.0;
    }
}

/* Distance between the boxes of two muscles (0 when they overlap). */
static double box_gap(const fm__muscle *a, const fm__muscle *b)
{
    double d2 = 0.0;
    for (int i = 0; i < 3; i++) {
        double gap =
            fmax((double)a->box_min[i] - b->box_max[i], (double)b->box_min[i] - a->box_max[i]);
        if (gap > 0.0)
            d2 += gap * gap;
    }
    return sqrt(d2);
}

/* How far from its rest position a vertex can be when muscle j applies in sequential mode.
 * Only the muscles that actually moved it count, and each of them had it inside its box, no
 * farther from j's box than the total movement S. So S is at most the sum of the bounds of the
 * earlier muscles within distance S of j's box; starting from the sum over all of them and
 * shrinking to that fixed point keeps every step an upper bound of S. */
static float sequential_margin(const fm_mesh *mesh, const fm__muscle *muscles, const double *bounds,
                               uint32_t j)
{
    double margin = 0.0;
    for (uint32_t i = 0; i < j; i++)
        margin += bounds[i];
    for (int round = 0; round < 64 && margin > 0.0; round++) {
        double next = 0.0;
        for (uint32_t i = 0; i < j; i++)
            if (box_gap(&muscles[i], &muscles[j]) <= margin)
                next += bounds[i];
        if (next >= margin)
            break;
        margin = next;
    }
    if (margin <= 0.0)
        return 0.0f;
    /* Float arithmetic can move a point by more than the exact bound: each += rounds to the
     * coordinate's grid (up to an ulp of the coordinate), and distance tests carry errors of
     * the same size. So widen by a few ulps of the largest coordinate in play per earlier
     * muscle, on top of a relative margin. */
    double scale = margin + muscles[j].radius + muscles[j].fall_end;
    for (int i = 0; i < 3; i++) {
        scale = fmax(scale, fmax(fabs(mesh->bounds_min[i]), fabs(mesh->bounds_max[i])));
        scale = fmax(scale, fmax(fabs(muscles[j].box_min[i]), fabs(muscles[j].box_max[i])));
    }
    margin = margin * (1.0 + 1e-5) + ((double)j + 3.0) * 4.0 * FLT_EPSILON * scale;
    return margin < FLT_MAX ? (float)margin : FLT_MAX;
}

/* Checks that need the derived parameters: a Waters muscle must have a length a float can
 * divide by, a rotation's largest angle must be finite, and no muscle may move a point beyond
 * the float range. */
static fm_result check_prepared(const fm__muscle *m, double bound, const checker *c)
{
    if (m->kind == FM_MUSCLE_WATERS && !(m->dir_length > 0.0f))
        return CHECK_FAIL(c, FM_ERR_RANGE,
                          "head (origin) and tail (target) coincide or are too close");
    if (m->kind == FM_MUSCLE_WATERS && !isfinite(m->dir_length))
        return CHECK_FAIL(c, FM_ERR_RANGE,
                          "head (origin) and tail (target) are too far apart for a float");
    double t = largest_magnitude(m->min_activation, m->max_activation);
    if (m->kind == FM_MUSCLE_ROTATION && !(t * fabs(m->angle_per_unit) < FLT_MAX))
        return CHECK_FAIL(c, FM_ERR_RANGE, "angle_per_unit %g times activation %g overflows",
                          (double)m->angle_per_unit, t);
    if (!(bound < FLT_MAX))
        return CHECK_FAIL(c, FM_ERR_RANGE,
                          "it can move a point farther than a float can hold (parameters or "
                          "activation range too large)");
    return FM_OK;
}

/* Whether muscle m may move vertex v, and with what: its rest-pose weight (rotation) or its
 * displacement at activation 1 from rest (other kinds) go to out.
 * margin is 0 in additive mode, where every muscle sees the rest pose. In sequential mode it is
 * how far the muscles before m can have moved a vertex, and the reach is widened by it, so that
 * every vertex that can be inside m's reach when m applies is visited. */
static int influence(const fm_mesh *mesh, const fm__muscle *m, const fm__group *group, float margin,
                     uint32_t v, float out[3], float *out_weight)
{
    float x = mesh->x[v], y = mesh->y[v], z = mesh->z[v];
    out[0] = out[1] = out[2] = 0.0f;
    *out_weight = 0.0f;
    if (m->desc.side == FM_SIDE_LEFT && !(x >= m->desc.side_plane_x))
        return 0;
    if (m->desc.side == FM_SIDE_RIGHT && !(x <= m->desc.side_plane_x))
        return 0;
    if (m->kind == FM_MUSCLE_ROTATION) {
        /* Rotation weights belong to the vertex and are fixed at rest; only the box widens. */
        if (!fm__in_box(m, margin, x, y, z))
            return 0;
        float w = group ? fm__group_weight(group, v)
                        : fm__falloff(fm__distance(m->origin, x, y, z), m->radius);
        out[0] = w;
        *out_weight = w;
        return w > 0.0f;
    }
    if (!fm__in_box(m, margin, x, y, z))
        return 0;
    /* A weight group masks the other kinds: outside it nothing moves, inside it scales. */
    float w = group ? fm__group_weight(group, v) : 1.0f;
    if (!(w > 0.0f))
        return 0;
    /* The kind's own reach, tested directly rather than through the displacement, so that a
     * vertex whose displacement happens to be zero at rest (a vertex at Pd) still counts. */
    if (m->kind == FM_MUSCLE_WATERS) {
        float vb[3] = {x - m->target[0], y - m->target[1], z - m->target[2]};
        float dist = sqrtf(vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]);
        if (!(dist <= m->fall_end + margin))
            return 0;
        if (margin == 0.0f) {
            if (!(dist > 0.0f && fm__waters_cos(m, vb, dist) >= m->cos_zone))
                return 0;
        }
    } else if (!(fm__distance(m->origin, x, y, z) < m->radius + margin)) {
        return 0;
    }
    fm__displacement(m, x, y, z, w, out);
    *out_weight = w;
    return 1;
}

static const fm__group *group_of(const fm_mesh *mesh, const fm__muscle *m)
{
    uint32_t g;
    if (!m->desc.weight_group || fm_mesh_find_group(mesh, m->desc.weight_group, &g) != FM_OK)
        return NULL;
    return &mesh->groups[g];
}

/* ---- build ------------------------------------------------------------------------------ */

fm_result fm_muscles_create(const fm_mesh *mesh, const fm_muscles_desc *desc, fm_muscles **out,
                            fm_error *err)
{
    uint32_t culprit;
    return fm__muscles_create(mesh, desc, out, err, &culprit);
}

fm_result fm__muscles_create(const fm_mesh *mesh, const fm_muscles_desc *desc, fm_muscles **out,
                             fm_error *err, uint32_t *culprit)
{
    *culprit = UINT32_MAX;
    if (out)
        *out = NULL;
    if (!mesh)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_muscles_create: mesh must not be NULL");
    fm_result checked = fm__check_desc(err, "fm_muscles_create", desc, desc ? desc->struct_size : 0,
                                       sizeof *desc, out, "out", "fm_muscles_desc_default");
    if (checked != FM_OK)
        return checked;
    if (desc->mode != FM_COMBINE_ADDITIVE && desc->mode != FM_COMBINE_SEQUENTIAL)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_muscles_create: mode %d is not an fm_combine_mode", (int)desc->mode);
    if (desc->muscle_count > 0 && !desc->muscles)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_muscles_create: muscles is NULL");
    if (desc->muscle_count > FM__MUSCLES_MAX)
        return fm__fail(err, FM_ERR_TOO_LARGE, "fm_muscles_create: %u muscles is too many",
                        (unsigned)desc->muscle_count);

    for (uint32_t i = 0; i < desc->muscle_count; i++) {
        checker c = {err, i, desc->muscles[i].name};
        fm_result r = check_muscle(mesh, &desc->muscles[i], &c);
        if (r != FM_OK) {
            *culprit = i;
            return r;
        }
    }

    fm_allocator a;
    fm__allocator_resolve(desc->allocator, &a);
    uint32_t n = desc->muscle_count;
    fm_result r = FM_OK;
    /* Scratch for the build: per-muscle names, derived parameters, counts, margins, bounds. */
    fm__layout sl = {0, 0};
    size_t onames = fm__layout_reserve(&sl, n, sizeof(fm__name_ref));
    size_t oproto = fm__layout_reserve(&sl, n, sizeof(fm__muscle));
    size_t ocounts = fm__layout_reserve(&sl, n, sizeof(uint32_t));
    size_t omargins = fm__layout_reserve(&sl, n, sizeof(float));
    size_t obounds = fm__layout_reserve(&sl, n, sizeof(double));
    size_t scratch_size = sl.size;
    unsigned char *scratch = fm__alloc(&a, scratch_size);
    unsigned char *block = NULL;
    fm__layout l = {0, 0};
    if (!scratch)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_muscles_create: out of memory");
    fm__name_ref *names = FM_CARVE(fm__name_ref, scratch, onames);
    fm__muscle *proto = FM_CARVE(fm__muscle, scratch, oproto);
    uint32_t *counts = FM_CARVE(uint32_t, scratch, ocounts);
    float *margins = FM_CARVE(float, scratch, omargins);
    double *bounds = FM_CARVE(double, scratch, obounds);

    /* Names must be unique; the sorted order is also the additive evaluation order. */
    for (uint32_t i = 0; i < n; i++) {
        names[i].name = desc->muscles[i].name;
        names[i].index = i;
    }
    uint32_t first, second;
    if (fm__sort_names(names, n, &first, &second)) {
        *culprit = second;
        r = fm__fail(err, FM_ERR_DUPLICATE_NAME,
                     "fm_muscles_create: muscles[%u] and muscles[%u] are both named '%s'",
                     (unsigned)first, (unsigned)second, desc->muscles[first].name);
        goto cleanup;
    }

    /* Pass 1: margins and influence counts, to size the block. */
    uint64_t pairs = 0;
    double total = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        prepare(mesh, &desc->muscles[i], &proto[i]);
        bounds[i] = move_bound(&proto[i]);
        total += bounds[i];
        checker c = {err, i, desc->muscles[i].name};
        r = check_prepared(&proto[i], bounds[i], &c);
        if (r != FM_OK) {
            *culprit = i;
            goto cleanup;
        }
    }
    double largest = 0.0;
    for (int i = 0; i < 3; i++)
        largest = fmax(largest, fmax(fabs(mesh->bounds_min[i]), fabs(mesh->bounds_max[i])));
    if (!(largest + total < FLT_MAX)) {
        r = fm__fail(err, FM_ERR_RANGE,
                     "fm_muscles_create: together the muscles can move vertices beyond the float "
                     "range");
        goto cleanup;
    }
    for (uint32_t i = 0; i < n; i++) {
        margins[i] =
            desc->mode == FM_COMBINE_SEQUENTIAL ? sequential_margin(mesh, proto, bounds, i) : 0.0f;
        const fm__group *g = group_of(mesh, &proto[i]);
        uint32_t count = 0;
        float unused[3], unused_weight;
        for (uint32_t v = 0; v < mesh->vertex_count; v++)
            count += (uint32_t)influence(mesh, &proto[i], g, margins[i], v, unused, &unused_weight);
        counts[i] = count;
        pairs += count;
    }
    fm__layout_reserve(&l, 1, sizeof(fm_muscles));
    size_t omuscles = fm__layout_reserve(&l, n, sizeof(fm__muscle));
    size_t oorder = fm__layout_reserve(&l, n, sizeof(uint32_t));
    for (uint32_t i = 0; i < n; i++) {
        fm__layout_reserve(&l, counts[i], sizeof(uint32_t));
        for (int c = 0; c < 3; c++)
            fm__layout_reserve(&l, counts[i], sizeof(float));
        fm__layout_reserve(&l, strlen(desc->muscles[i].name) + 1, 1);
        if (desc->muscles[i].weight_group)
            fm__layout_reserve(&l, strlen(desc->muscles[i].weight_group) + 1, 1);
    }
    if (l.overflow) {
        r = fm__fail(err, FM_ERR_TOO_LARGE, "fm_muscles_create: the layer is too large");
        goto cleanup;
    }
    block = fm__alloc(&a, l.size);
    if (!block) {
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_muscles_create: out of memory (%zu bytes)",
                     l.size);
        goto cleanup;
    }

    /* Pass 2: carve and fill, in the same order as the layout pass. */
    fm_muscles *layer = FM_CARVE(fm_muscles, block, 0);
    memset(layer, 0, sizeof *layer);
    layer->allocator = a;
    layer->block_size = l.size;
    layer->mesh = mesh;
    layer->mode = desc->mode;
    layer->count = n;
    layer->pairs = pairs;
    layer->muscles = FM_CARVE(fm__muscle, block, omuscles);
    layer->order = FM_CARVE(uint32_t, block, oorder);
    fm__layout carve = {oorder + (size_t)n * sizeof(uint32_t), 0};
    for (uint32_t i = 0; i < n; i++) {
        fm__muscle *m = &layer->muscles[i];
        *m = proto[i];
        m->count = counts[i];
        m->vertices =
            FM_CARVE(uint32_t, block, fm__layout_reserve(&carve, counts[i], sizeof(uint32_t)));
        m->dx = FM_CARVE(float, block, fm__layout_reserve(&carve, counts[i], sizeof(float)));
        m->dy = FM_CARVE(float, block, fm__layout_reserve(&carve, counts[i], sizeof(float)));
        m->dz = FM_CARVE(float, block, fm__layout_reserve(&carve, counts[i], sizeof(float)));
        m->name =
            FM_CARVE(char, block, fm__layout_reserve(&carve, strlen(desc->muscles[i].name) + 1, 1));
        strcpy(m->name, desc->muscles[i].name);
        m->desc.name = m->name;
        if (desc->muscles[i].weight_group) {
            m->weight_group =
                FM_CARVE(char, block,
                         fm__layout_reserve(&carve, strlen(desc->muscles[i].weight_group) + 1, 1));
            strcpy(m->weight_group, desc->muscles[i].weight_group);
            m->desc.weight_group = m->weight_group;
        }
        const fm__group *g = group_of(mesh, m);
        uint32_t k = 0;
        for (uint32_t v = 0; v < mesh->vertex_count; v++) {
            float d[3], w;
            /* k < count guards against pass 2 ever disagreeing with pass 1's count. */
            if (k < counts[i] && influence(mesh, m, g, margins[i], v, d, &w)) {
                m->vertices[k] = v;
                /* The sequential kernel computes displacements on the fly and needs only the
                 * vertex's weight; rotations keep theirs in dx in both modes. */
                if (desc->mode == FM_COMBINE_SEQUENTIAL)
                    d[0] = w;
                m->dx[k] = d[0];
                m->dy[k] = d[1];
                m->dz[k] = d[2];
                k++;
            }
        }
        layer->order[i] = desc->mode == FM_COMBINE_ADDITIVE ? names[i].index : i;
    }
    *out = layer;
    fm__ok(err);

cleanup:
    fm__free(&a, scratch, scratch_size);
    return r;
}

void fm_muscles_destroy(fm_muscles *muscles)
{
    if (!muscles)
        return;
    fm_allocator a = muscles->allocator;
    fm__free(&a, muscles, muscles->block_size);
}

/* ---- queries ---------------------------------------------------------------------------- */

uint32_t fm_muscles_count(const fm_muscles *muscles) { return muscles ? muscles->count : 0; }
const fm_mesh *fm_muscles_mesh(const fm_muscles *muscles) { return muscles ? muscles->mesh : NULL; }
int32_t fm_muscles_mode(const fm_muscles *muscles)
{
    return muscles ? muscles->mode : FM_COMBINE_NONE;
}
uint64_t fm_muscles_pair_count(const fm_muscles *muscles) { return muscles ? muscles->pairs : 0; }

const char *fm_muscles_name(const fm_muscles *muscles, uint32_t muscle)
{
    return muscles && muscle < muscles->count ? muscles->muscles[muscle].name : NULL;
}

uint32_t fm_muscles_influence_count(const fm_muscles *muscles, uint32_t muscle)
{
    return muscles && muscle < muscles->count ? muscles->muscles[muscle].count : 0;
}

static const char *muscle_name(const void *layer, uint32_t i)
{
    return ((const fm_muscles *)layer)->muscles[i].name;
}

fm_result fm_muscles_find(const fm_muscles *muscles, const char *name, uint32_t *out_index)
{
    if (!muscles || !name || !out_index)
        return FM_ERR_INVALID_ARG;
    uint32_t i = fm__find_name(name, muscles->count, muscle_name, muscles);
    if (i == UINT32_MAX)
        return FM_ERR_NOT_FOUND;
    *out_index = i;
    return FM_OK;
}

fm_result fm_muscles_get_desc(const fm_muscles *muscles, uint32_t muscle, fm_muscle_desc *out)
{
    if (!muscles || !out)
        return FM_ERR_INVALID_ARG;
    if (muscle >= muscles->count)
        return FM_ERR_INDEX_RANGE;
    *out = muscles->muscles[muscle].desc;
    return FM_OK;
}
