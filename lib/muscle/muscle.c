/* Muscle layer: validates the muscle descriptors, finds each muscle's influence over the mesh
 * and precomputes its per-vertex displacements, once, in the layout its kernels read (kernel.h);
 * evaluation lives in evaluate.c and the kernel files. */
#include "muscle.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "constants.h"
#include "error.h"
#include "formula.h"
#include "kernel.h"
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
    desc->gain_axes[0] = desc->gain_axes[4] = desc->gain_axes[8] = 1.0f;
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

/* Which muscle a check is about, for its message: "fm_x: muscles[3] 'jaw': ...". */
typedef struct checker {
    fm_error *err;
    const char *fn; /* the function the caller called */
    uint32_t index;
    const char *name;
} checker;

#define CHECK_FAIL(c, code, ...) fail_muscle((c), (code), __VA_ARGS__)

static fm_result fail_muscle(const checker *c, fm_result code, const char *fmt, ...)
    FM_PRINTF(3, 4);

static fm_result fail_muscle(const checker *c, fm_result code, const char *fmt, ...)
{
    char where[FM_ERROR_MESSAGE_SIZE];
    snprintf(where, sizeof where, "%s: muscles[%u] '%s'", c->fn, (unsigned)c->index,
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

/* A sphincter's gain axes (finite, as every float field) must be orthonormal rows: turning
 * them is what lets the same muscle act alike on a turned face. Rows that are nearly so are
 * used as given, not normalised. Other kinds ignore them. */
static fm_result check_gain_axes(const fm_muscle_desc *d, const checker *c)
{
    const float *a = d->gain_axes;
    for (int k = 0; k < 3; k++) {
        const float *row = a + 3 * k;
        double len = sqrt((double)row[0] * row[0] + (double)row[1] * row[1] +
                          (double)row[2] * row[2]);
        if (!(fabs(len - 1.0) <= FM__GAIN_AXES_TOLERANCE))
            return CHECK_FAIL(c, FM_ERR_RANGE,
                              "gain_axes row %d (%g, %g, %g) must have unit length (got %g)", k,
                              (double)row[0], (double)row[1], (double)row[2], len);
    }
    static const int pairs[3][2] = {{0, 1}, {0, 2}, {1, 2}};
    for (int k = 0; k < 3; k++) {
        int i = pairs[k][0], j = pairs[k][1];
        const float *p = a + 3 * i, *q = a + 3 * j;
        double dot = (double)p[0] * q[0] + (double)p[1] * q[1] + (double)p[2] * q[2];
        if (!(fabs(dot) <= FM__GAIN_AXES_TOLERANCE))
            return CHECK_FAIL(c, FM_ERR_RANGE,
                              "gain_axes rows %d and %d must be orthogonal (dot product %g)", i,
                              j, dot);
    }
    return FM_OK;
}

/* The checks one descriptor needs on its own (struct sizes are checked as it is read). */
static fm_result check_muscle(const fm_mesh *mesh, const fm_muscle_desc *d, const checker *c)
{
    if (!d->name || !d->name[0])
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "a muscle needs a non-empty name");
    if (d->kind < FM_MUSCLE_LINEAR || d->kind > FM_MUSCLE_SHAPE)
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "kind %d is not an fm_muscle_kind", (int)d->kind);
    /* Shape lists on another kind are a mistake (a reused descriptor), not something to drop. */
    if (d->kind != FM_MUSCLE_SHAPE && (d->shape_count || d->shape_vertices || d->shape_offsets))
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG,
                          "shape_count, shape_vertices and shape_offsets must be 0 and NULL on "
                          "a muscle that is not a shape");
    if (d->kind == FM_MUSCLE_SHAPE && d->shape_count && (!d->shape_vertices || !d->shape_offsets))
        return CHECK_FAIL(c, FM_ERR_INVALID_ARG, "shape_%s must not be NULL (shape_count %u)",
                          !d->shape_vertices ? "vertices" : "offsets", (unsigned)d->shape_count);
    if (d->kind == FM_MUSCLE_SHAPE && d->shape_count > mesh->vertex_count)
        return CHECK_FAIL(c, FM_ERR_INDEX_RANGE,
                          "shape_count %u is more vertices than the mesh has (%u)",
                          (unsigned)d->shape_count, (unsigned)mesh->vertex_count);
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
                  {"gain_axes", d->gain_axes, 9},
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
    for (int i = 0; i < 3 && (d->flags & FM_MUSCLE_HAS_BOX); i++) {
        double lo = d->box_min[i], hi = d->box_max[i];
        if (lo > hi)
            return CHECK_FAIL(c, FM_ERR_RANGE, "box_min.%c %g is above box_max.%c %g", "xyz"[i], lo,
                              "xyz"[i], hi);
    }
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
    if (d->kind == FM_MUSCLE_SPHINCTER && (r = check_gain_axes(d, c)) != FM_OK)
        return r;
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

/* A sphincter's gain matrix (muscle.h), in double, rounded once; only for axes that are not
 * exactly the identity rows (-0 counts as 0), decided here once for every frame. */
static void prepare_gain_axes(const fm_muscle_desc *d, fm__muscle *m)
{
    const float *a = d->gain_axes;
    int identity = 1;
    for (int i = 0; i < 9; i++)
        identity &= a[i] == (i % 4 == 0 ? 1.0f : 0.0f);
    m->gain_turned = !identity;
    if (identity)
        return;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double sum = 0.0;
            for (int k = 0; k < 3; k++)
                sum += (double)d->gain[k] * a[3 * k + i] * a[3 * k + j];
            m->gain_matrix[3 * i + j] = (float)sum;
        }
}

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
    if (d->kind == FM_MUSCLE_SPHINCTER)
        prepare_gain_axes(d, m);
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
        m->cos_zone = (float)cos((double)d->zone_degrees * FM_PI / 180.0);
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
    } else if (d->kind == FM_MUSCLE_SHAPE) {
        /* The extent of the listed vertices at rest (zeros when there are none): a shape moves
         * them wherever they are, so only the sequential margins of later muscles read it. */
        for (int i = 0; i < 3; i++) {
            m->box_min[i] = d->shape_count ? INFINITY : 0.0f;
            m->box_max[i] = d->shape_count ? -INFINITY : 0.0f;
        }
        for (uint32_t k = 0; k < d->shape_count; k++) {
            uint32_t v = d->shape_vertices[k]; /* checked: below the vertex count */
            const float p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
            for (int i = 0; i < 3; i++) {
                m->box_min[i] = fminf(m->box_min[i], p[i]);
                m->box_max[i] = fmaxf(m->box_max[i], p[i]);
            }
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
    m->box_given = (d->flags & FM_MUSCLE_HAS_BOX) != 0;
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
        /* On orthonormal axes the gain matrix stretches by at most max |K|; rows off by up to
         * the 1e-4 tolerated stretch it by at most (1 + 1e-4)^2 + 2e-4 < 1 + 1e-3 times that. */
        double k = fmax(fabs(m->gain[0]), fmax(fabs(m->gain[1]), fabs(m->gain[2])));
        if (m->gain_turned)
            k *= 1.0 + 1e-3;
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
    case FM_MUSCLE_SHAPE: { /* the longest offset; a weight group's weights are at most 1 */
        double longest = 0.0;
        const float *o = m->desc.shape_offsets;
        for (uint32_t k = 0; k < m->desc.shape_count; k++) {
            const double x = o[3 * (size_t)k], y = o[3 * (size_t)k + 1], z = o[3 * (size_t)k + 2];
            longest = fmax(longest, sqrt(x * x + y * y + z * z));
        }
        return longest * t;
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
    /* The formulas scale by the activation before they meet the (possibly tiny) distance, so
     * these products must fit a float even where the motion itself is small. */
    if (m->kind == FM_MUSCLE_SPHINCTER) {
        double k = fmax(fabs(m->gain[0]), fmax(fabs(m->gain[1]), fabs(m->gain[2])));
        if (m->gain_turned)
            k *= 1.0 + 1e-3;
        if (!(k * t < FLT_MAX))
            return CHECK_FAIL(c, FM_ERR_RANGE, "gain %g times activation %g overflows", k, t);
    }
    if (m->kind == FM_MUSCLE_WATERS && !(t / m->cos_zone < FLT_MAX))
        return CHECK_FAIL(c, FM_ERR_RANGE,
                          "activation %g over the cosine of the zone (%g) overflows", t,
                          (double)m->cos_zone);
    if (!(bound < FLT_MAX))
        return CHECK_FAIL(c, FM_ERR_RANGE,
                          "it can move a point farther than a float can hold (parameters or "
                          "activation range too large)");
    /* Building the layer computes each muscle's motion at activation 1 (additive layers keep
     * and scale it), so that motion must fit a float too, even when the activation range
     * never reaches 1. */
    if (m->kind != FM_MUSCLE_ROTATION && t > 0.0 && t < 1.0 && !(bound / t < FLT_MAX))
        return CHECK_FAIL(c, FM_ERR_RANGE,
                          "at activation 1 it would move a point farther than a float can hold "
                          "(its parameters are too large)");
    return FM_OK;
}

/* Whether muscle m may move vertex v, and with what: its rest-pose weight (rotation) or its
 * displacement at activation 1 from rest (other kinds) go to out.
 * margin is 0 in additive mode, where every muscle sees the rest pose. In sequential mode it is
 * how far the muscles before m can have moved a vertex, and the reach is widened by it, so that
 * every vertex that can be inside m's reach when m applies is visited. */
static int influence(const fm_mesh *mesh, const fm__muscle *m, const fm__group *group, float margin,
                     const uint32_t *slot, uint32_t v, float out[3], float *out_weight)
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
    if (m->kind == FM_MUSCLE_SHAPE) {
        /* Its listed vertices, masked at rest: a shape does not depend on positions, so no
         * sequential margin widens its box. slot[v]: v's entry in the list, or UINT32_MAX. */
        uint32_t k = slot[v];
        if (k == UINT32_MAX || !fm__in_box(m, 0.0f, x, y, z))
            return 0;
        float w = group ? fm__group_weight(group, v) : 1.0f;
        if (!(w > 0.0f))
            return 0;
        const float *offset = m->desc.shape_offsets + 3 * (size_t)k;
        for (int i = 0; i < 3; i++)
            out[i] = w * offset[i]; /* w = 1 gives the offset exactly */
        *out_weight = w;
        return 1;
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

/* One build of a layer: the caller's descriptors as read, and the scratch it works in. */
typedef struct build {
    const fm_mesh *mesh;
    const char *fn; /* the function the caller called, for messages */
    fm_error *err;
    uint32_t *culprit; /* the muscle a failure is about, or UINT32_MAX */
    fm_muscles_desc desc;
    size_t stride; /* of desc.muscles: its elements' struct_size */
    fm_allocator allocator;
    /* Scratch, one block of scratch_size bytes, one entry per muscle. */
    unsigned char *scratch;
    size_t scratch_size;
    fm__name_ref *names; /* sorted by name once checked: the additive order */
    fm__muscle *proto;   /* the muscles as built, but for their arrays and name copies */
    uint32_t *slot;      /* per vertex: its entry in the shape at hand, or UINT32_MAX */
    size_t slot_size;    /* its bytes; a block of its own, made at the first shape */
    float *margins;      /* how far the muscles before it can push a vertex (sequential) */
    double *bounds;      /* move_bound of each */
    uint64_t pairs;
    fm__kernels kernels; /* the layer's, chosen first */
} build;

static fm_result fail_layer(const build *b, fm_result code, const char *fmt, ...) FM_PRINTF(3, 4);

static fm_result fail_layer(const build *b, fm_result code, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fm__fail_in(b->err, code, b->fn, fmt, ap);
    va_end(ap);
    return code;
}

static void plan_scratch(fm__layout *l, build *b)
{
    uint32_t n = b->desc.muscle_count;
    FM_LAYOUT_TAKE(l, b->names, n);
    FM_LAYOUT_TAKE(l, b->proto, n);
    FM_LAYOUT_TAKE(l, b->margins, n);
    FM_LAYOUT_TAKE(l, b->bounds, n);
}

/* Reads the layer's descriptor (NULL: no muscles, additive), checks what concerns the whole
 * layer and allocates the scratch. */
static fm_result open_build(build *b, const fm_muscles_desc *desc)
{
    fm_muscles_desc_default(&b->desc);
    fm_result r = fm__desc_read(b->err, b->fn, "desc", &b->desc, sizeof b->desc, desc);
    if (r != FM_OK)
        return r;
    const fm_muscles_desc *d = &b->desc;
    if (d->mode != FM_COMBINE_ADDITIVE && d->mode != FM_COMBINE_SEQUENTIAL)
        return fail_layer(b, FM_ERR_INVALID_ARG, "desc->mode %d is not an fm_combine_mode",
                          (int)d->mode);
    if (d->muscle_count > FM__MUSCLES_MAX)
        return fail_layer(b, FM_ERR_TOO_LARGE, "%u muscles is too many (at most %u)",
                          (unsigned)d->muscle_count, (unsigned)FM__MUSCLES_MAX);
    r = fm__desc_array(b->err, b->fn, "desc->muscles", d->muscles, d->muscle_count,
                       sizeof(fm_muscle_desc), &b->stride);
    if (r != FM_OK)
        return r;
    fm__allocator_resolve(d->allocator, &b->allocator);

    /* At most FM__MUSCLES_MAX entries of each: the sizes cannot overflow. */
    fm__layout l = fm__layout_sizing();
    plan_scratch(&l, b);
    b->scratch_size = l.size;
    b->scratch = fm__alloc(&b->allocator, l.size);
    if (!b->scratch)
        return fail_layer(b, FM_ERR_OUT_OF_MEMORY, "out of memory (%zu bytes of scratch)", l.size);
    l = fm__layout_over(b->scratch);
    plan_scratch(&l, b);
    return FM_OK;
}

/* Reads element i of the caller's muscle array into *d.
 *
 * An element may be shorter than this library's fm_muscle_desc (from a program built against
 * an older header). Its fields past struct_size take the values fm_muscle_desc_default gives
 * for the element's own kind, as the program's call of that initialiser would have set them
 * had its header known them. The defaults are per kind, so the kind is read first. It is the
 * second field and lies inside every struct_size fm__desc_array accepts on a 64-bit target
 * (at least 8); only a 4-byte element on a 32-bit target lacks it, and check_muscle rejects
 * that element, which has neither kind nor name. */
static fm_result read_muscle(const build *b, uint32_t i, fm_muscle_desc *d)
{
    const unsigned char *src = fm__desc_at(b->desc.muscles, b->stride, i);
    int32_t kind = FM_MUSCLE_NONE;
    if (b->stride >= offsetof(fm_muscle_desc, kind) + sizeof kind)
        memcpy(&kind, src + offsetof(fm_muscle_desc, kind), sizeof kind);
    fm_muscle_desc_default(d, kind);
    char what[sizeof "desc->muscles[4294967295]"];
    snprintf(what, sizeof what, "desc->muscles[%u]", (unsigned)i);
    return fm__desc_read(b->err, b->fn, what, d, sizeof *d, src);
}

/* The slot map (build.slot) for shape d: slot[v] = the entry listing v, the others staying
 * UINT32_MAX. The first entry that lists a vertex again is returned in *again (UINT32_MAX when
 * none does); the filling stops there, so only the entries before it are set. */
static void fill_slots(const build *b, const fm_muscle_desc *d, uint32_t *again)
{
    *again = UINT32_MAX;
    for (uint32_t k = 0; k < d->shape_count; k++) {
        uint32_t v = d->shape_vertices[k];
        if (b->slot[v] != UINT32_MAX) {
            *again = k;
            return;
        }
        b->slot[v] = k;
    }
}

/* Clears what fill_slots set for d (its vertices are in range), back to UINT32_MAX. */
static void clear_slots(const build *b, const fm_muscle_desc *d)
{
    for (uint32_t k = 0; k < d->shape_count; k++)
        b->slot[d->shape_vertices[k]] = UINT32_MAX;
}

/* A shape's lists: vertices in range and distinct, offsets finite. The slot map is made at
 * the first shape with vertices, as scratch. */
static fm_result check_shape(build *b, const fm_muscle_desc *d, const checker *c)
{
    const uint32_t vc = b->mesh->vertex_count;
    for (uint32_t k = 0; k < d->shape_count; k++) {
        uint32_t v = d->shape_vertices[k];
        if (v >= vc)
            return CHECK_FAIL(c, FM_ERR_INDEX_RANGE,
                              "shape_vertices[%u] is vertex %u, but the mesh has %u vertices",
                              (unsigned)k, (unsigned)v, (unsigned)vc);
        for (int i = 0; i < 3; i++)
            if (!isfinite(d->shape_offsets[3 * (size_t)k + (size_t)i]))
                return CHECK_FAIL(c, FM_ERR_NOT_FINITE,
                                  "shape_offsets[%u] (vertex %u) is not finite", (unsigned)k,
                                  (unsigned)v);
    }
    if (d->shape_count == 0)
        return FM_OK;
    if (!b->slot) {
        b->slot_size = (size_t)vc * sizeof *b->slot;
        b->slot = fm__alloc(&b->allocator, b->slot_size);
        if (!b->slot)
            return CHECK_FAIL(c, FM_ERR_OUT_OF_MEMORY, "out of memory (%zu bytes of scratch)",
                              b->slot_size);
        memset(b->slot, 0xff, b->slot_size);
    }
    uint32_t again;
    fill_slots(b, d, &again);
    uint32_t first = again == UINT32_MAX ? 0 : b->slot[d->shape_vertices[again]];
    /* Clear up to the repeat only: entries after it were not set. */
    for (uint32_t k = 0; k < (again == UINT32_MAX ? d->shape_count : again); k++)
        b->slot[d->shape_vertices[k]] = UINT32_MAX;
    if (again != UINT32_MAX)
        return CHECK_FAIL(c, FM_ERR_INDEX_RANGE,
                          "shape_vertices[%u] and shape_vertices[%u] are both vertex %u",
                          (unsigned)first, (unsigned)again, (unsigned)d->shape_vertices[again]);
    return FM_OK;
}

/* Reads and checks every muscle, and derives its parameters into proto. */
static fm_result read_muscles(build *b)
{
    for (uint32_t i = 0; i < b->desc.muscle_count; i++) {
        fm_muscle_desc d;
        fm_result r = read_muscle(b, i, &d);
        checker c = {b->err, b->fn, i, d.name};
        if (r == FM_OK)
            r = check_muscle(b->mesh, &d, &c);
        if (r == FM_OK && d.kind == FM_MUSCLE_SHAPE)
            r = check_shape(b, &d, &c);
        if (r != FM_OK) {
            *b->culprit = i;
            return r;
        }
        prepare(b->mesh, &d, &b->proto[i]);
        b->names[i].name = d.name;
        b->names[i].index = i;
    }
    return FM_OK;
}

/* Names must be unique; sorting them also gives the additive evaluation order. */
static fm_result check_names(build *b)
{
    uint32_t first, second;
    if (!fm__sort_names(b->names, b->desc.muscle_count, &first, &second))
        return FM_OK;
    *b->culprit = second;
    return fail_layer(b, FM_ERR_DUPLICATE_NAME, "muscles[%u] and muscles[%u] are both named '%s'",
                      (unsigned)first, (unsigned)second, b->proto[first].desc.name);
}

/* How far from its pivot a vertex can be when rotation m turns it: the vertex lies in m's box
 * and within `moved` of the mesh's rest bounds, where moved is how far the muscles before m can
 * have moved it (0 in additive mode; the box widens by as much in sequential mode). 0 when no
 * vertex can be in the box. */
static double pivot_reach(const fm__muscle *m, const fm_mesh *mesh, double moved)
{
    double far2 = 0.0;
    for (int i = 0; i < 3; i++) {
        double lo = fmax(m->box_min[i], mesh->bounds_min[i]) - moved;
        double hi = fmin(m->box_max[i], mesh->bounds_max[i]) + moved;
        if (lo > hi)
            return 0.0;
        double d = fmax(fabs(lo - m->pivot[i]), fabs(hi - m->pivot[i]));
        far2 += d * d;
    }
    return sqrt(far2);
}

/* Bounds each muscle's movement; no muscle, nor all of them together, may move a vertex
 * beyond the float range. A rotation works on v = P - pivot and sums a few terms of v's size,
 * even at angle 0, so v must stay well inside the float range for every vertex it may turn
 * (or a far pivot gives infinities that cancel into NaN). In sequential mode a vertex an
 * earlier muscle moved far may come to a rotation, which then turns it by a chord longer than
 * its rest bound: `reach` counts those chords, for the float range only (the bounds that set
 * the sequential margins stay those of the rest pose). */
static fm_result check_reach(build *b)
{
    const fm_mesh *mesh = b->mesh;
    int sequential = b->desc.mode == FM_COMBINE_SEQUENTIAL;
    double reach = 0.0;
    for (uint32_t i = 0; i < b->desc.muscle_count; i++) {
        const fm__muscle *m = &b->proto[i];
        b->bounds[i] = move_bound(m);
        checker c = {b->err, b->fn, i, m->desc.name};
        fm_result r = check_prepared(m, b->bounds[i], &c);
        double step = b->bounds[i];
        if (r == FM_OK && m->kind == FM_MUSCLE_ROTATION) {
            double far = pivot_reach(m, mesh, sequential ? reach : 0.0);
            if (!(far < FLT_MAX / 8.0))
                r = CHECK_FAIL(&c, FM_ERR_RANGE,
                               "pivot (%g, %g, %g) is too far from the vertices it turns for a "
                               "float",
                               (double)m->pivot[0], (double)m->pivot[1], (double)m->pivot[2]);
            double t = largest_magnitude(m->min_activation, m->max_activation);
            if (sequential)
                step = fmax(step, far * fmin(t * fabs(m->angle_per_unit), 2.0));
        }
        if (r != FM_OK) {
            *b->culprit = i;
            return r;
        }
        reach += step;
    }
    double largest = 0.0;
    for (int i = 0; i < 3; i++)
        largest = fmax(largest, fmax(fabs(mesh->bounds_min[i]), fabs(mesh->bounds_max[i])));
    if (!(largest + reach < FLT_MAX))
        return fail_layer(b, FM_ERR_RANGE,
                          "together the muscles can move vertices beyond the float range");
    return FM_OK;
}

/* Counts the vertices each muscle can move (its margin first, in sequential mode). */
static void count_influence(build *b)
{
    const fm_mesh *mesh = b->mesh;
    b->pairs = 0;
    for (uint32_t i = 0; i < b->desc.muscle_count; i++) {
        fm__muscle *m = &b->proto[i];
        b->margins[i] = b->desc.mode == FM_COMBINE_SEQUENTIAL
                            ? sequential_margin(mesh, b->proto, b->bounds, i)
                            : 0.0f;
        const fm__group *g = group_of(mesh, m);
        uint32_t count = 0, runs = 0, again;
        int previous = 0;
        float unused[3], unused_weight;
        const int shape = m->kind == FM_MUSCLE_SHAPE;
        if (shape)
            fill_slots(b, &m->desc, &again); /* checked distinct: again is UINT32_MAX */
        for (uint32_t v = 0; v < mesh->vertex_count && (!shape || m->desc.shape_count); v++) {
            int in = influence(mesh, m, g, b->margins[i], b->slot, v, unused, &unused_weight);
            runs += (uint32_t)(in && !previous); /* a run starts after a vertex not in the list */
            count += (uint32_t)in;
            previous = in;
        }
        if (shape)
            clear_slots(b, &m->desc);
        m->count = count;
        m->run_count = runs;
        b->pairs += count;
    }
}

/* One muscle's arrays and name copies, which follow the layer's struct in its block. */
static void plan_muscle(fm__layout *l, fm__muscle *m, const build *b)
{
    FM_LAYOUT_TAKE(l, m->vertices, m->count);
    FM_LAYOUT_TAKE(l, m->dx, m->count);
    FM_LAYOUT_TAKE(l, m->dy, m->count);
    FM_LAYOUT_TAKE(l, m->dz, m->count);
    FM_LAYOUT_TAKE(l, m->name, strlen(m->desc.name) + 1);
    if (m->desc.weight_group)
        FM_LAYOUT_TAKE(l, m->weight_group, strlen(m->desc.weight_group) + 1);
    m->shape_vertices = NULL;
    m->shape_offsets = NULL;
    if (m->desc.shape_count) { /* at most the vertex count: no overflow */
        FM_LAYOUT_TAKE(l, m->shape_vertices, m->desc.shape_count);
        m->shape_offsets = fm__layout_take(l, m->desc.shape_count, 3 * sizeof(float));
    }
    m->run_vertex = m->run_entry = NULL;
    m->disp = m->basis = NULL;
    if (!b->kernels.fast_layout || b->desc.mode != FM_COMBINE_ADDITIVE)
        return;
    /* Entries of 12 or 3 floats: fm__layout_take checks the products for overflow. */
    if (m->kind == FM_MUSCLE_ROTATION) {
        m->basis = fm__layout_take(l, m->count, 12 * sizeof(float));
    } else {
        FM_LAYOUT_TAKE(l, m->run_vertex, m->run_count);
        FM_LAYOUT_TAKE(l, m->run_entry, (size_t)m->run_count + 1);
        m->disp = fm__layout_take(l, m->count, 3 * sizeof(float));
    }
}

/* The layer's arrays, in one order for sizing and carving. The muscles' own arrays are taken
 * into proto (the caller's names still in proto's desc), which is then copied into place. */
static void plan_layer(fm__layout *l, fm_muscles *layer, build *b)
{
    FM_LAYOUT_TAKE(l, layer->muscles, b->desc.muscle_count);
    FM_LAYOUT_TAKE(l, layer->order, b->desc.muscle_count);
    layer->rest = NULL;
    if (b->kernels.fast_layout)
        layer->rest = fm__layout_take(l, (size_t)b->mesh->vertex_count + FM__REST_PADDING,
                                      3 * sizeof(float));
    for (uint32_t i = 0; i < b->desc.muscle_count; i++)
        plan_muscle(l, &b->proto[i], b);
}

/* Fills the fast layout of a muscle whose list is filled, if it has one (plan_muscle). */
static void fill_fast(const fm_mesh *mesh, fm__muscle *m)
{
    if (m->basis) {
        for (uint32_t k = 0; k < m->count; k++) {
            uint32_t v = m->vertices[k];
            const float p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
            fm__rotation_basis(m, p, m->basis + (size_t)k * 12);
        }
    }
    if (m->disp) {
        uint32_t r = 0;
        for (uint32_t k = 0; k < m->count; k++) {
            if (k == 0 || m->vertices[k] != m->vertices[k - 1] + 1) {
                m->run_vertex[r] = m->vertices[k];
                m->run_entry[r++] = k;
            }
            m->disp[(size_t)k * 3] = m->dx[k];
            m->disp[(size_t)k * 3 + 1] = m->dy[k];
            m->disp[(size_t)k * 3 + 2] = m->dz[k];
        }
        m->run_entry[r] = m->count; /* r == run_count: both passes test the same vertices */
    }
}

/* Fills a carved muscle: its name copies, and the vertices it can move with their
 * displacement at activation 1 from rest (additive) or their weight (sequential mode, and
 * rotations in both modes). */
static void fill_muscle(const build *b, fm__muscle *m, float margin, int32_t mode)
{
    const fm_mesh *mesh = b->mesh;
    strcpy(m->name, m->desc.name);
    m->desc.name = m->name;
    if (m->desc.weight_group) {
        strcpy(m->weight_group, m->desc.weight_group);
        m->desc.weight_group = m->weight_group;
    }
    const int shape = m->kind == FM_MUSCLE_SHAPE;
    if (shape) {
        uint32_t again, n = m->desc.shape_count;
        if (n) {
            memcpy(m->shape_vertices, m->desc.shape_vertices, n * sizeof *m->shape_vertices);
            memcpy(m->shape_offsets, m->desc.shape_offsets, 3 * (size_t)n * sizeof(float));
        }
        m->desc.shape_vertices = m->shape_vertices;
        m->desc.shape_offsets = m->shape_offsets;
        fill_slots(b, &m->desc, &again);
    }
    const fm__group *g = group_of(mesh, m);
    uint32_t k = 0;
    for (uint32_t v = 0; v < mesh->vertex_count && k < m->count; v++) {
        float d[3], w;
        /* k < count guards against this pass ever disagreeing with count_influence. */
        if (influence(mesh, m, g, margin, b->slot, v, d, &w)) {
            m->vertices[k] = v;
            /* The sequential kernel computes displacements on the fly and needs only the
             * vertex's weight; rotations keep theirs in dx in both modes, shapes their
             * offsets. */
            if (mode == FM_COMBINE_SEQUENTIAL && !shape)
                d[0] = w;
            m->dx[k] = d[0];
            m->dy[k] = d[1];
            m->dz[k] = d[2];
            k++;
        }
    }
    if (shape)
        clear_slots(b, &m->desc);
    fill_fast(mesh, m);
}

/* Lays the layer out in one block and fills it. */
static fm_result assemble(build *b, fm_muscles **out)
{
    fm__layout l = fm__layout_sizing();
    fm_muscles sizing;
    fm__layout_take(&l, 1, sizeof sizing);
    plan_layer(&l, &sizing, b);
    if (l.overflow)
        return fail_layer(b, FM_ERR_TOO_LARGE, "the layer is too large");
    unsigned char *block = fm__alloc(&b->allocator, l.size);
    if (!block)
        return fail_layer(b, FM_ERR_OUT_OF_MEMORY, "out of memory (%zu bytes)", l.size);

    size_t size = l.size;
    l = fm__layout_over(block);
    fm_muscles *layer = fm__layout_take(&l, 1, sizeof *layer);
    memset(layer, 0, sizeof *layer);
    plan_layer(&l, layer, b);
    layer->allocator = b->allocator;
    layer->block_size = size;
    layer->mesh = b->mesh;
    layer->mode = b->desc.mode;
    layer->count = b->desc.muscle_count;
    layer->pairs = b->pairs;
    layer->kernels = b->kernels;
    if (layer->rest) {
        const fm_mesh *mesh = b->mesh;
        for (uint32_t v = 0; v < mesh->vertex_count; v++) {
            layer->rest[(size_t)v * 3] = mesh->x[v];
            layer->rest[(size_t)v * 3 + 1] = mesh->y[v];
            layer->rest[(size_t)v * 3 + 2] = mesh->z[v];
        }
        for (uint32_t i = 0; i < 3 * FM__REST_PADDING; i++)
            layer->rest[(size_t)mesh->vertex_count * 3 + i] = 0.0f;
    }
    for (uint32_t i = 0; i < layer->count; i++) {
        fm__muscle *m = &layer->muscles[i];
        *m = b->proto[i];
        fill_muscle(b, m, b->margins[i], layer->mode);
        layer->order[i] = layer->mode == FM_COMBINE_ADDITIVE ? b->names[i].index : i;
    }
    *out = layer;
    return FM_OK;
}

fm_result fm_muscles_create(const fm_mesh *mesh, const fm_muscles_desc *desc, fm_muscles **out,
                            fm_error *err)
{
    uint32_t culprit;
    return fm__muscles_create(mesh, desc, out, err, "fm_muscles_create", &culprit);
}

fm_result fm__muscles_create(const fm_mesh *mesh, const fm_muscles_desc *desc, fm_muscles **out,
                             fm_error *err, const char *fn, uint32_t *culprit)
{
    *culprit = UINT32_MAX;
    if (out)
        *out = NULL;
    if (!mesh || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: %s must not be NULL", fn,
                        !mesh ? "mesh" : "out");
    build b;
    memset(&b, 0, sizeof b);
    b.mesh = mesh;
    b.fn = fn;
    b.err = err;
    b.culprit = culprit;
    fm__kernels_choose(&b.kernels);
    fm_result r = open_build(&b, desc);
    if (r == FM_OK)
        r = read_muscles(&b);
    if (r == FM_OK)
        r = check_names(&b);
    if (r == FM_OK)
        r = check_reach(&b);
    if (r == FM_OK) {
        count_influence(&b);
        r = assemble(&b, out);
    }
    fm__free(&b.allocator, b.scratch, b.scratch_size);
    fm__free(&b.allocator, b.slot, b.slot_size);
    if (r == FM_OK)
        fm__ok(err);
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

fm_result fm_muscles_get_info(const fm_muscles *muscles, fm_muscles_info *info)
{
    if (!muscles || !info)
        return FM_ERR_INVALID_ARG;
    fm_muscles_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = (uint32_t)sizeof local;
    local.muscle_count = muscles->count;
    local.mode = muscles->mode;
    local.mesh = muscles->mesh;
    local.pair_count = muscles->pairs;
    local.kernel = muscles->kernels.name;
    return fm__info_write(info, &local, sizeof local);
}

fm_result fm_muscles_get_muscle(const fm_muscles *muscles, uint32_t muscle, fm_muscle_desc *out,
                                uint32_t *out_influence)
{
    if (!muscles || !out)
        return FM_ERR_INVALID_ARG;
    if (muscle >= muscles->count)
        return FM_ERR_INDEX_RANGE;
    const fm__muscle *m = &muscles->muscles[muscle];
    fm_result r = fm__info_write(out, &m->desc, sizeof m->desc);
    if (r == FM_OK && out_influence)
        *out_influence = m->count;
    return r;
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
