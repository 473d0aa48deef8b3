/* Solving for values: the action units, muscles or ARKit weights that best reproduce target
 * positions (facemuscle.h, "Solving"; docs/manual.md gives the method).
 *
 * In additive mode a vertex's position is its rest position plus one displacement per muscle,
 * each a function of that muscle's activation alone. Displacement and shape muscles are linear
 * (their displacement at activation 1, kept by the layer, is their exact derivative), rotations
 * are not (their derivative w k x (p - pivot) is taken at the current angle). The muscle Gram
 * matrix G = sum_i w_i D_a(i) . D_b(i) of the linear muscles is computed once at creation; each
 * step adds the rotations' rows, maps G to the unknowns (B'GB, B the unknowns' muscle weights),
 * and hands the quadratic model to the box-and-L1 solver (box_qp.h). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "arkit.h"
#include "block.h"
#include "box_qp.h"
#include "error.h"
#include "formula.h"
#include "rig.h"
#include "similarity.h"

/* The most muscles or unknowns a solver takes: its matrices are square in them. */
#define SOLVE_MAX 1024u
#define ITERATIONS_DEFAULT 30u
#define TOLERANCE_DEFAULT 1e-6
/* A ridge added to every system, relative to the motion scale S: far below what a fit can
 * show, it keeps duplicate columns (mouthPressLeft and mouthPressRight are both half of AU24)
 * solvable when the caller asks for no regularization. */
#define RIDGE 1e-9
/* Halvings of a step that does not lower the objective before the solve stops there. */
#define BACKTRACKS 12
#define NONE UINT32_MAX

struct fm_solver {
    fm_allocator allocator;
    size_t block_size;
    const fm_rig *rig;
    const fm_muscles *layer;
    int32_t space;
    uint32_t flags;
    uint32_t n; /* unknowns */
    uint32_t m; /* muscles of the layer */
    uint32_t t; /* targets */
    uint32_t v; /* vertices of the mesh */
    double regularization, sparsity, tolerance;
    double scale; /* S of the header: the mean motion energy of one unknown */
    uint32_t max_iterations;

    uint32_t *target_vertex; /* t: the vertex of each target */
    uint32_t *slot;          /* v: each vertex's target, or NONE */
    float *weight;           /* t */
    double weight_sum;

    double *lower, *upper;            /* n */
    uint32_t *map_first;              /* n + 1: unknown c drives entries [first[c], first[c+1]) */
    uint32_t *map_muscle;             /* of these muscles */
    double *map_weight;               /* with these weights */
    uint8_t *driven;                  /* m: some unknown drives the muscle */
    uint32_t rotation_count;          /* driven rotation muscles */
    uint32_t *rotations;              /* their muscle ids */
    uint32_t *rotation_first;         /* rotation_count + 1: entries of the column buffer */
    float *rotation_column;           /* 3 floats an entry of the muscle's list: w dp/da */
    uint32_t *overlap_first;          /* rotation_count + 1 */
    uint32_t *overlap;                /* the muscles whose targets each rotation shares */
    double *gram_static;              /* m x m, the linear muscles' part of G */

    /* Scratch of one solve. */
    float *activations; /* m: B x, before the muscles clamp it */
    float *positions;   /* v x 3 */
    double *scatter;    /* v x 3, all 0 between uses */
    double *gram;       /* m x m */
    double *gradient;   /* m */
    double *gram_map;   /* m x n: G B */
    double *h, *c;      /* n x n, n: the model 1/2 x'Hx - c'x */
    double *x, *x_step, *x_try;
    double *qp_work;
    uint32_t *qp_index;
    uint8_t *qp_state;
    double *given;   /* t x 3: the caller's targets */
    double *posed;   /* t x 3: the current positions of the target vertices */
    double *aligned; /* t x 3: the targets in the rig's frame */
    fm__similarity pose;
};

/* ---- descriptors --------------------------------------------------------------------------- */

void fm_solver_desc_default(fm_solver_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
    desc->space = FM_SOLVE_ACTION_UNITS;
    desc->regularization = 1e-4f;
    desc->sparsity = 1e-4f;
}

static const fm__muscle *muscle_of(const fm_solver *s, uint32_t i)
{
    return &s->layer->muscles[i];
}

/* ---- the unknowns' muscle weights (B) ------------------------------------------------------- */

/* Adds weight w on muscle i to the entries of one unknown [first, *count), merging a muscle
 * that is already there. Counts only while muscles is NULL. */
static void map_add(uint32_t *muscles, double *weights, uint32_t first, uint32_t *count,
                    uint32_t i, double w)
{
    if (muscles)
        for (uint32_t k = first; k < *count; k++)
            if (muscles[k] == i) {
                weights[k] += w;
                return;
            }
    if (muscles) {
        muscles[*count] = i;
        weights[*count] = w;
    }
    (*count)++;
}

/* Fills B (or, with muscles NULL, counts an upper bound of its entries) for the space. */
static uint32_t map_fill(const fm_rig *rig, int32_t space, uint32_t *first, uint32_t *muscles,
                         double *weights)
{
    uint32_t count = 0;
    uint32_t n = space == FM_SOLVE_MUSCLES       ? rig->muscle_count
                 : space == FM_SOLVE_ACTION_UNITS ? rig->action_unit_count
                                                  : FM_ARKIT_SHAPE_COUNT;
    for (uint32_t c = 0; c < n; c++) {
        uint32_t start = count;
        if (first)
            first[c] = start;
        if (space == FM_SOLVE_MUSCLES) {
            map_add(muscles, weights, start, &count, c, 1.0);
            continue;
        }
        if (space == FM_SOLVE_ACTION_UNITS) {
            const fm__action_unit *u = &rig->action_units[c];
            for (uint32_t k = 0; k < u->channel_count; k++)
                map_add(muscles, weights, start, &count, u->muscles[k], u->weights[k]);
            continue;
        }
        fm_arkit_shape shape = {sizeof shape, 0, NULL, NULL};
        fm_arkit_get_shape(c, &shape);
        for (uint32_t k = 0; k < shape.term_count; k++) {
            uint32_t unit;
            if (fm_rig_find_action_unit(rig, shape.terms[k].action_unit, &unit) != FM_OK)
                continue; /* a unit this rig lacks: the term moves nothing here */
            const fm__action_unit *u = &rig->action_units[unit];
            for (uint32_t j = 0; j < u->channel_count; j++)
                map_add(muscles, weights, start, &count, u->muscles[j],
                        (double)shape.terms[k].value * u->weights[j]);
        }
    }
    if (first)
        first[n] = count;
    return count;
}

/* ---- layout --------------------------------------------------------------------------------- */

typedef struct solver_sizes {
    uint32_t n, m, t, v, map_entries, rotation_count, rotation_entries, overlaps;
} solver_sizes;

static void plan(fm__layout *l, const solver_sizes *z, fm_solver *s)
{
    size_t mm = (size_t)z->m * z->m, nn = (size_t)z->n * z->n;
    FM_LAYOUT_TAKE(l, s->target_vertex, z->t);
    FM_LAYOUT_TAKE(l, s->slot, z->v);
    FM_LAYOUT_TAKE(l, s->weight, z->t);
    FM_LAYOUT_TAKE(l, s->lower, z->n);
    FM_LAYOUT_TAKE(l, s->upper, z->n);
    FM_LAYOUT_TAKE(l, s->map_first, z->n + 1);
    FM_LAYOUT_TAKE(l, s->map_muscle, z->map_entries);
    FM_LAYOUT_TAKE(l, s->map_weight, z->map_entries);
    FM_LAYOUT_TAKE(l, s->driven, z->m);
    FM_LAYOUT_TAKE(l, s->rotations, z->rotation_count);
    FM_LAYOUT_TAKE(l, s->rotation_first, z->rotation_count + 1);
    FM_LAYOUT_TAKE(l, s->rotation_column, (size_t)3 * z->rotation_entries);
    FM_LAYOUT_TAKE(l, s->overlap_first, z->rotation_count + 1);
    FM_LAYOUT_TAKE(l, s->overlap, z->overlaps);
    FM_LAYOUT_TAKE(l, s->gram_static, mm);
    FM_LAYOUT_TAKE(l, s->activations, z->m);
    FM_LAYOUT_TAKE(l, s->positions, (size_t)3 * z->v);
    FM_LAYOUT_TAKE(l, s->scatter, (size_t)3 * z->v);
    FM_LAYOUT_TAKE(l, s->gram, mm);
    FM_LAYOUT_TAKE(l, s->gradient, z->m);
    FM_LAYOUT_TAKE(l, s->gram_map, (size_t)z->m * z->n);
    FM_LAYOUT_TAKE(l, s->h, nn);
    FM_LAYOUT_TAKE(l, s->c, z->n);
    FM_LAYOUT_TAKE(l, s->x, z->n);
    FM_LAYOUT_TAKE(l, s->x_step, z->n);
    FM_LAYOUT_TAKE(l, s->x_try, z->n);
    FM_LAYOUT_TAKE(l, s->qp_work, (size_t)fm__box_qp_work_size(z->n));
    FM_LAYOUT_TAKE(l, s->qp_index, z->n);
    FM_LAYOUT_TAKE(l, s->qp_state, z->n);
    FM_LAYOUT_TAKE(l, s->given, (size_t)3 * z->t);
    FM_LAYOUT_TAKE(l, s->posed, (size_t)3 * z->t);
    FM_LAYOUT_TAKE(l, s->aligned, (size_t)3 * z->t);
}

/* ---- the model ------------------------------------------------------------------------------ */

/* Muscle i's derivative at target entry k of its list, when the entry's vertex is a target:
 * the layer's displacement at activation 1 for a linear muscle, the rotation's column
 * otherwise. */
static void derivative(const fm_solver *s, uint32_t i, uint32_t rotation, uint32_t k,
                       double out[3])
{
    const fm__muscle *m = muscle_of(s, i);
    if (rotation == NONE) {
        out[0] = m->dx[k];
        out[1] = m->dy[k];
        out[2] = m->dz[k];
        return;
    }
    const float *col = s->rotation_column + 3 * ((size_t)s->rotation_first[rotation] + k);
    out[0] = col[0];
    out[1] = col[1];
    out[2] = col[2];
}

/* The index of muscle i among the driven rotations, or NONE. */
static uint32_t rotation_index(const fm_solver *s, uint32_t i)
{
    for (uint32_t r = 0; r < s->rotation_count; r++)
        if (s->rotations[r] == i)
            return r;
    return NONE;
}

/* The rotations' columns at the current activations: d/da of pivot + R(w a k)(p - pivot) is
 * w k x (that point - pivot), k the angle per unit along the unit axis. A clamped activation
 * has no derivative. Entries of vertices that are not targets stay 0. */
static void rotation_columns(fm_solver *s)
{
    const fm_mesh *mesh = s->layer->mesh;
    for (uint32_t r = 0; r < s->rotation_count; r++) {
        const fm__muscle *m = muscle_of(s, s->rotations[r]);
        float a = s->activations[s->rotations[r]];
        float t = a < m->min_activation ? m->min_activation
                  : a > m->max_activation ? m->max_activation
                                          : a;
        float *col = s->rotation_column + 3 * (size_t)s->rotation_first[r];
        for (uint32_t k = 0; k < m->count; k++) {
            uint32_t vtx = m->vertices[k];
            float *o = col + 3 * (size_t)k;
            if (s->slot[vtx] == NONE)
                continue;
            float p[3] = {mesh->x[vtx], mesh->y[vtx], mesh->z[vtx]};
            fm__rotate(m, m->dx[k] * t * m->angle_per_unit, p);
            double w = (double)m->dx[k] * m->angle_per_unit;
            double d[3] = {p[0] - m->pivot[0], p[1] - m->pivot[1], p[2] - m->pivot[2]};
            const float *ax = m->axis;
            o[0] = (float)(w * (ax[1] * d[2] - ax[2] * d[1]));
            o[1] = (float)(w * (ax[2] * d[0] - ax[0] * d[2]));
            o[2] = (float)(w * (ax[0] * d[1] - ax[1] * d[0]));
        }
    }
}

/* Writes w times muscle i's derivatives into the scatter buffer (add 0) or clears them. */
static void scatter_muscle(fm_solver *s, uint32_t i, uint32_t rotation, int clear)
{
    const fm__muscle *m = muscle_of(s, i);
    for (uint32_t k = 0; k < m->count; k++) {
        uint32_t slot = s->slot[m->vertices[k]];
        if (slot == NONE)
            continue;
        double *o = s->scatter + 3 * (size_t)m->vertices[k];
        double d[3];
        derivative(s, i, rotation, k, d);
        for (int a = 0; a < 3; a++)
            o[a] = clear ? 0.0 : s->weight[slot] * d[a];
    }
}

/* sum over muscle j's target entries of its derivative . the scatter buffer. */
static double dot_scattered(const fm_solver *s, uint32_t j, uint32_t rotation)
{
    const fm__muscle *m = muscle_of(s, j);
    double sum = 0.0;
    for (uint32_t k = 0; k < m->count; k++) {
        if (s->slot[m->vertices[k]] == NONE)
            continue;
        const double *o = s->scatter + 3 * (size_t)m->vertices[k];
        double d[3];
        derivative(s, j, rotation, k, d);
        sum += o[0] * d[0] + o[1] * d[1] + o[2] * d[2];
    }
    return sum;
}

/* G of the linear muscles, once. */
static void static_gram(fm_solver *s)
{
    uint32_t m = s->m;
    memset(s->gram_static, 0, (size_t)m * m * sizeof(double));
    for (uint32_t a = 0; a < m; a++) {
        if (!s->driven[a] || muscle_of(s, a)->kind == FM_MUSCLE_ROTATION)
            continue;
        scatter_muscle(s, a, NONE, 0);
        for (uint32_t b = a; b < m; b++)
            if (s->driven[b] && muscle_of(s, b)->kind != FM_MUSCLE_ROTATION) {
                double g = dot_scattered(s, b, NONE);
                s->gram_static[(size_t)a * m + b] = s->gram_static[(size_t)b * m + a] = g;
            }
        scatter_muscle(s, a, NONE, 1);
    }
}

/* The muscles (driven, with a target vertex in common) each rotation's rows need, marking the
 * rotation's targets in the scatter buffer. */
static void find_overlaps(fm_solver *s)
{
    uint32_t count = 0;
    for (uint32_t r = 0; r < s->rotation_count; r++) {
        s->overlap_first[r] = count;
        const fm__muscle *rm = muscle_of(s, s->rotations[r]);
        for (uint32_t k = 0; k < rm->count; k++)
            if (s->slot[rm->vertices[k]] != NONE)
                s->scatter[3 * (size_t)rm->vertices[k]] = 1.0;
        for (uint32_t b = 0; b < s->m; b++) {
            if (!s->driven[b])
                continue;
            const fm__muscle *bm = muscle_of(s, b);
            int shared = 0;
            for (uint32_t k = 0; k < bm->count && !shared; k++)
                shared = s->scatter[3 * (size_t)bm->vertices[k]] != 0.0;
            if (shared)
                s->overlap[count++] = b;
        }
        for (uint32_t k = 0; k < rm->count; k++)
            s->scatter[3 * (size_t)rm->vertices[k]] = 0.0;
    }
    s->overlap_first[s->rotation_count] = count;
}

/* G at the current activations: the static part and the rotations' rows. A muscle clamped
 * at the end of its range keeps its columns: its motion is flat beyond the end, but a model
 * that said so would let the step move its unknowns freely, and moving back inside the range
 * is not free (the penalties make that the way the step goes). */
static void current_gram(fm_solver *s)
{
    uint32_t m = s->m;
    memcpy(s->gram, s->gram_static, (size_t)m * m * sizeof(double));
    rotation_columns(s);
    for (uint32_t r = 0; r < s->rotation_count; r++) {
        uint32_t a = s->rotations[r];
        scatter_muscle(s, a, r, 0);
        for (uint32_t o = s->overlap_first[r]; o < s->overlap_first[r + 1]; o++) {
            uint32_t b = s->overlap[o];
            double g = dot_scattered(s, b, rotation_index(s, b));
            s->gram[(size_t)a * m + b] = s->gram[(size_t)b * m + a] = g;
        }
        scatter_muscle(s, a, r, 1);
    }
}

/* A = B'GB into s->h (n x n), through s->gram_map = GB. */
static void map_gram(fm_solver *s)
{
    uint32_t m = s->m, n = s->n;
    for (uint32_t i = 0; i < m; i++)
        for (uint32_t c = 0; c < n; c++) {
            double sum = 0.0;
            for (uint32_t e = s->map_first[c]; e < s->map_first[c + 1]; e++)
                sum += s->gram[(size_t)i * m + s->map_muscle[e]] * s->map_weight[e];
            s->gram_map[(size_t)i * n + c] = sum;
        }
    for (uint32_t c = 0; c < n; c++)
        for (uint32_t d = 0; d < n; d++) {
            double sum = 0.0;
            for (uint32_t e = s->map_first[c]; e < s->map_first[c + 1]; e++)
                sum += s->map_weight[e] * s->gram_map[(size_t)s->map_muscle[e] * n + d];
            s->h[(size_t)c * n + d] = sum;
        }
}

/* The activations B x (unclamped: the muscles clamp them) and the positions they give. */
static void evaluate(fm_solver *s, const double *x)
{
    memset(s->activations, 0, s->m * sizeof(float));
    for (uint32_t c = 0; c < s->n; c++)
        if (x[c] != 0.0)
            for (uint32_t e = s->map_first[c]; e < s->map_first[c + 1]; e++)
                s->activations[s->map_muscle[e]] += (float)(x[c] * s->map_weight[e]);
    fm_muscles_evaluate(s->layer, s->activations, s->m, s->positions, 3 * sizeof(float));
    for (uint32_t j = 0; j < s->t; j++)
        for (int a = 0; a < 3; a++)
            s->posed[3 * (size_t)j + a] = s->positions[3 * (size_t)s->target_vertex[j] + a];
}

/* The fit term sum w |p - t|^2 at the last evaluation, and its largest distance. */
static double fit_error(const fm_solver *s, double *out_max)
{
    double sum = 0.0, worst = 0.0;
    for (uint32_t j = 0; j < s->t; j++) {
        double d2 = 0.0;
        for (int a = 0; a < 3; a++) {
            double d = s->posed[3 * (size_t)j + a] - s->aligned[3 * (size_t)j + a];
            d2 += d * d;
        }
        sum += s->weight[j] * d2;
        if (s->weight[j] > 0.0f && d2 > worst)
            worst = d2;
    }
    if (out_max)
        *out_max = sqrt(worst);
    return sum;
}

/* E of the header at x, after evaluate(s, x). */
static double energy(const fm_solver *s, const double *x)
{
    double penalty = 0.0;
    for (uint32_t c = 0; c < s->n; c++)
        penalty += s->regularization * x[c] * x[c] + 2.0 * s->sparsity * fabs(x[c]);
    return fit_error(s, NULL) + s->scale * penalty;
}

/* FM_SOLVE_ALIGN: the pose of the current positions in the targets' frame, and the targets
 * brought into the rig's frame by its inverse; without it the targets as given. */
static void align(fm_solver *s)
{
    if (s->flags & FM_SOLVE_ALIGN)
        fm__similarity_fit(s->posed, s->given, s->weight, s->t, &s->pose);
    for (uint32_t j = 0; j < s->t; j++)
        fm__similarity_invert(&s->pose, s->given + 3 * (size_t)j, s->aligned + 3 * (size_t)j);
}

/* The quadratic model of E at x (after evaluate(s, x)): H = B'GB + S (regularization + ridge),
 * c = B' J'W (t - p) + B'GB x, and the L1 weight S sparsity. */
static void build_model(fm_solver *s, const double *x)
{
    uint32_t m = s->m, n = s->n;
    current_gram(s);
    map_gram(s);
    for (uint32_t i = 0; i < m; i++) {
        s->gradient[i] = 0.0;
        if (!s->driven[i])
            continue;
        const fm__muscle *mu = muscle_of(s, i);
        uint32_t r = mu->kind == FM_MUSCLE_ROTATION ? rotation_index(s, i) : NONE;
        double sum = 0.0;
        for (uint32_t k = 0; k < mu->count; k++) {
            uint32_t j = s->slot[mu->vertices[k]];
            if (j == NONE)
                continue;
            double d[3];
            derivative(s, i, r, k, d);
            for (int a = 0; a < 3; a++)
                sum += s->weight[j] * d[a] *
                       (s->aligned[3 * (size_t)j + a] - s->posed[3 * (size_t)j + a]);
        }
        s->gradient[i] = sum;
    }
    for (uint32_t c = 0; c < n; c++) {
        double sum = 0.0;
        for (uint32_t e = s->map_first[c]; e < s->map_first[c + 1]; e++)
            sum += s->map_weight[e] * s->gradient[s->map_muscle[e]];
        for (uint32_t d = 0; d < n; d++)
            sum += s->h[(size_t)c * n + d] * x[d];
        s->c[c] = sum;
    }
    for (uint32_t c = 0; c < n; c++)
        s->h[(size_t)c * n + c] += s->scale * (s->regularization + RIDGE);
}

/* Whether the model of the last step could differ from E: a rotation turned before or after
 * it (`turned`: before), or a muscle's activation is past the end of its range. */
static int nonlinear(const fm_solver *s, int turned)
{
    if (turned)
        return 1;
    for (uint32_t i = 0; i < s->m; i++) {
        const fm__muscle *mu = muscle_of(s, i);
        float a = s->activations[i];
        if (!s->driven[i])
            continue;
        if (a < mu->min_activation || a > mu->max_activation)
            return 1;
        if (mu->kind == FM_MUSCLE_ROTATION && a != 0.0f)
            return 1;
    }
    return 0;
}

/* Whether a driven rotation turns at the last evaluation. */
static int turning(const fm_solver *s)
{
    for (uint32_t r = 0; r < s->rotation_count; r++)
        if (s->activations[s->rotations[r]] != 0.0f)
            return 1;
    return 0;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* S: the median diagonal of B'GB at rest over the unknowns that move a target (1 when none
 * does: then every value solves to 0 whatever S is). The median, not the mean, so that the
 * jaw's large motion does not make the penalties heavy for the small units (the nose's). */
static double motion_scale(fm_solver *s)
{
    memset(s->activations, 0, s->m * sizeof(float));
    current_gram(s);
    map_gram(s);
    uint32_t moving = 0;
    for (uint32_t c = 0; c < s->n; c++) {
        double d = s->h[(size_t)c * s->n + c];
        if (d > 0.0)
            s->x[moving++] = d; /* x is free until a solve */
    }
    if (!moving)
        return 1.0;
    qsort(s->x, moving, sizeof *s->x, compare_doubles);
    return moving % 2 ? s->x[moving / 2] : 0.5 * (s->x[moving / 2 - 1] + s->x[moving / 2]);
}

/* ---- creating ------------------------------------------------------------------------------- */

static fm_result check_desc(const fm_rig *rig, const fm_solver_desc *d, uint32_t n,
                            const char *fn, fm_error *err)
{
    if (d->flags & ~(uint32_t)FM_SOLVE_ALIGN)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->flags 0x%x has unknown bits", fn,
                        (unsigned)d->flags);
    if (rig->muscles->mode != FM_COMBINE_ADDITIVE)
        return fm__fail(err, FM_ERR_UNSUPPORTED,
                        "%s: the rig's muscles are in sequential mode, where one muscle's motion "
                        "depends on the others'; solving needs an additive rig",
                        fn);
    if (rig->muscle_count > SOLVE_MAX || n > SOLVE_MAX)
        return fm__fail(err, FM_ERR_TOO_LARGE, "%s: muscles %u and unknowns %u (at most %u each)",
                        fn, (unsigned)rig->muscle_count, (unsigned)n, SOLVE_MAX);
    if (d->vertex_count > 0 && !d->vertices)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->vertices is NULL with %u vertices",
                        fn, (unsigned)d->vertex_count);
    const float factors[2] = {d->regularization, d->sparsity};
    static const char *const names[2] = {"regularization", "sparsity"};
    for (int k = 0; k < 2; k++) {
        if (!isfinite(factors[k]))
            return fm__fail(err, FM_ERR_NOT_FINITE, "%s: desc->%s is not finite", fn, names[k]);
        if (factors[k] < 0.0f)
            return fm__fail(err, FM_ERR_RANGE, "%s: desc->%s %g is negative", fn, names[k],
                            (double)factors[k]);
    }
    if (d->max_iterations > 1000)
        return fm__fail(err, FM_ERR_RANGE, "%s: desc->max_iterations %u is above 1000", fn,
                        (unsigned)d->max_iterations);
    if (!isfinite(d->tolerance))
        return fm__fail(err, FM_ERR_NOT_FINITE, "%s: desc->tolerance is not finite", fn);
    if (d->tolerance < 0.0f || d->tolerance >= 1.0f)
        return fm__fail(err, FM_ERR_RANGE, "%s: desc->tolerance %g is outside [0, 1)", fn,
                        (double)d->tolerance);
    uint32_t t = d->vertex_count ? d->vertex_count : rig->vertex_count;
    if ((d->flags & FM_SOLVE_ALIGN) && t < 3)
        return fm__fail(err, FM_ERR_RANGE,
                        "%s: FM_SOLVE_ALIGN needs 3 or more target vertices (got %u)", fn,
                        (unsigned)t);
    for (uint32_t j = 0; j < d->vertex_count; j++)
        if (d->vertices[j] >= rig->vertex_count)
            return fm__fail(err, FM_ERR_INDEX_RANGE,
                            "%s: desc->vertices[%u] is %u, past the mesh's %u vertices", fn,
                            (unsigned)j, (unsigned)d->vertices[j], (unsigned)rig->vertex_count);
    double total = 0.0;
    for (uint32_t j = 0; d->weights && j < t; j++) {
        if (!isfinite(d->weights[j]))
            return fm__fail(err, FM_ERR_NOT_FINITE, "%s: desc->weights[%u] is not finite", fn,
                            (unsigned)j);
        if (d->weights[j] < 0.0f)
            return fm__fail(err, FM_ERR_RANGE, "%s: desc->weights[%u] %g is negative", fn,
                            (unsigned)j, (double)d->weights[j]);
        total += d->weights[j];
    }
    if (d->weights && !(total > 0.0))
        return fm__fail(err, FM_ERR_RANGE, "%s: desc->weights are all 0", fn);
    for (uint32_t c = 0; c < n; c++) {
        if (d->lower && !isfinite(d->lower[c]))
            return fm__fail(err, FM_ERR_NOT_FINITE, "%s: desc->lower[%u] is not finite", fn,
                            (unsigned)c);
        if (d->upper && !isfinite(d->upper[c]))
            return fm__fail(err, FM_ERR_NOT_FINITE, "%s: desc->upper[%u] is not finite", fn,
                            (unsigned)c);
    }
    return FM_OK;
}

/* The space's own bounds of each unknown, then the caller's where given; FM_ERR_INVALID_ARG
 * for a lower bound above its upper bound. */
static fm_result set_bounds(fm_solver *s, const fm_solver_desc *d, const char *fn, fm_error *err)
{
    for (uint32_t c = 0; c < s->n; c++) {
        double lo = 0.0, hi = 1.0;
        if (s->space == FM_SOLVE_MUSCLES) {
            lo = muscle_of(s, c)->min_activation;
            hi = muscle_of(s, c)->max_activation;
        }
        s->lower[c] = d->lower ? d->lower[c] : lo;
        s->upper[c] = d->upper ? d->upper[c] : hi;
        if (s->lower[c] > s->upper[c])
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "%s: unknown %u's lower bound %g is above its upper bound %g", fn,
                            (unsigned)c, s->lower[c], s->upper[c]);
    }
    return FM_OK;
}

/* Targets, slots and weights; FM_ERR_INVALID_ARG for a vertex given twice. */
static fm_result set_targets(fm_solver *s, const fm_solver_desc *d, const char *fn,
                             fm_error *err)
{
    for (uint32_t i = 0; i < s->v; i++)
        s->slot[i] = NONE;
    s->weight_sum = 0.0;
    for (uint32_t j = 0; j < s->t; j++) {
        uint32_t vtx = d->vertex_count ? d->vertices[j] : j;
        if (s->slot[vtx] != NONE)
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "%s: desc->vertices[%u] repeats vertex %u (first at [%u])", fn,
                            (unsigned)j, (unsigned)vtx, (unsigned)s->slot[vtx]);
        s->slot[vtx] = j;
        s->target_vertex[j] = vtx;
        s->weight[j] = d->weights ? d->weights[j] : 1.0f;
        s->weight_sum += s->weight[j];
    }
    return FM_OK;
}

/* The driven rotations and where their columns go. */
static void find_rotations(fm_solver *s)
{
    uint32_t count = 0, entries = 0;
    for (uint32_t i = 0; i < s->m; i++) {
        if (!s->driven[i] || muscle_of(s, i)->kind != FM_MUSCLE_ROTATION)
            continue;
        s->rotations[count] = i;
        s->rotation_first[count] = entries;
        count++;
        entries += muscle_of(s, i)->count;
    }
    s->rotation_first[count] = entries;
    s->rotation_count = count;
}

fm_result fm_solver_create(const fm_rig *rig, const fm_solver_desc *desc, fm_solver **out,
                           fm_error *err)
{
    static const char fn[] = "fm_solver_create";
    if (out)
        *out = NULL;
    if (!rig || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: rig and out must not be NULL", fn);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    fm_result r = fm__desc_read(err, fn, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    if (d.space < FM_SOLVE_ACTION_UNITS || d.space > FM_SOLVE_ARKIT)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: desc->space %d is not an fm_solve_space",
                        fn, (int)d.space);
    solver_sizes z = {0};
    z.m = rig->muscle_count;
    z.v = rig->vertex_count;
    z.t = d.vertex_count ? d.vertex_count : rig->vertex_count;
    z.n = d.space == FM_SOLVE_MUSCLES       ? rig->muscle_count
          : d.space == FM_SOLVE_ACTION_UNITS ? rig->action_unit_count
                                            : FM_ARKIT_SHAPE_COUNT;
    r = check_desc(rig, &d, z.n, fn, err);
    if (r != FM_OK)
        return r;
    z.map_entries = map_fill(rig, d.space, NULL, NULL, NULL);
    /* Room for every rotation of the layer, driven or not, and for each to share targets with
     * every muscle: bounds, so that the block is sized before the targets are known. */
    for (uint32_t i = 0; i < z.m; i++)
        if (rig->muscles->muscles[i].kind == FM_MUSCLE_ROTATION) {
            z.rotation_count++;
            z.rotation_entries += rig->muscles->muscles[i].count;
        }
    z.overlaps = z.rotation_count * z.m;

    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    fm_solver sizing;
    fm__layout l = fm__layout_sizing();
    fm__layout_take(&l, 1, sizeof sizing);
    plan(&l, &z, &sizing);
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, "%s: the solver's size overflows", fn);
    size_t size = l.size;
    void *block = fm__alloc(&a, size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    l = fm__layout_over(block);
    fm_solver *s = fm__layout_take(&l, 1, sizeof *s);
    memset(s, 0, sizeof *s);
    plan(&l, &z, s);
    s->allocator = a;
    s->block_size = size;
    s->rig = rig;
    s->layer = rig->muscles;
    s->space = d.space;
    s->flags = d.flags;
    s->n = z.n;
    s->m = z.m;
    s->t = z.t;
    s->v = z.v;
    s->regularization = d.regularization;
    s->sparsity = d.sparsity;
    s->tolerance = d.tolerance > 0.0f ? d.tolerance : TOLERANCE_DEFAULT;
    s->max_iterations = d.max_iterations ? d.max_iterations : ITERATIONS_DEFAULT;
    r = set_targets(s, &d, fn, err);
    if (r == FM_OK)
        r = set_bounds(s, &d, fn, err);
    if (r != FM_OK) {
        fm__free(&a, block, size);
        return r;
    }
    map_fill(rig, d.space, s->map_first, s->map_muscle, s->map_weight);
    memset(s->driven, 0, z.m);
    for (uint32_t e = 0; e < s->map_first[z.n]; e++)
        s->driven[s->map_muscle[e]] = 1;
    memset(s->scatter, 0, (size_t)3 * z.v * sizeof(double));
    memset(s->rotation_column, 0, (size_t)3 * z.rotation_entries * sizeof(float));
    find_rotations(s);
    find_overlaps(s);
    static_gram(s);
    s->scale = motion_scale(s);
    *out = s;
    fm__ok(err);
    return FM_OK;
}

void fm_solver_destroy(fm_solver *solver)
{
    if (solver)
        fm__free(&solver->allocator, solver, solver->block_size);
}

fm_result fm_solver_get_info(const fm_solver *solver, fm_solver_info *info)
{
    if (!solver)
        return FM_ERR_INVALID_ARG;
    fm_solver_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.space = solver->space;
    local.unknown_count = solver->n;
    local.vertex_count = solver->t;
    local.flags = solver->flags;
    return fm__info_write(info, &local, sizeof local);
}

/* ---- solving -------------------------------------------------------------------------------- */

static void report_write(const fm_solver *s, uint32_t iterations, double fit, double worst,
                         double rest_fit, fm_solve_report *out)
{
    fm_solve_report local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.iterations = iterations;
    local.rms_error = (float)sqrt(fit / s->weight_sum);
    local.max_error = (float)worst;
    local.rest_rms_error = (float)sqrt(rest_fit / s->weight_sum);
    local.scale = (float)s->pose.scale;
    for (int k = 0; k < 9; k++)
        local.rotation[k] = (float)s->pose.rotation[k];
    for (int k = 0; k < 3; k++)
        local.translation[k] = (float)s->pose.translation[k];
    fm__info_write(out, &local, sizeof local);
}

/* One Gauss-Newton step from s->x (evaluated, with E at `e`): the model's minimiser, halved
 * until E does not rise. Returns the new E, s->x and the evaluation moved to it, or `e` with
 * s->x kept (and re-evaluated) when no step lowers E. */
static double step(fm_solver *s, double e)
{
    uint32_t n = s->n;
    build_model(s, s->x);
    memcpy(s->x_step, s->x, n * sizeof(double));
    fm__box_qp qp = {n,         s->h,        s->c,        s->lower, s->upper,
                     s->scale * s->sparsity, s->qp_work, s->qp_index, s->qp_state};
    fm__box_qp_solve(&qp, s->x_step);
    double beta = 1.0;
    for (int tries = 0; tries <= BACKTRACKS; tries++, beta *= 0.5) {
        for (uint32_t c = 0; c < n; c++) {
            /* Between two points within the bounds, but x + (step - x) need not round back
             * onto a bound it reaches: hence the clamp. */
            double v = s->x[c] + beta * (s->x_step[c] - s->x[c]);
            s->x_try[c] = v < s->lower[c] ? s->lower[c] : v > s->upper[c] ? s->upper[c] : v;
        }
        evaluate(s, s->x_try);
        double e_try = energy(s, s->x_try);
        if (e_try <= e) {
            memcpy(s->x, s->x_try, n * sizeof(double));
            return e_try;
        }
    }
    evaluate(s, s->x);
    return e;
}

fm_result fm_solver_solve(fm_solver *solver, const float *targets, uint32_t stride,
                          const float *initial, float *out, uint32_t count,
                          fm_solve_report *report)
{
    fm_solver *s = solver;
    if (!s || !targets || !out || count != s->n)
        return FM_ERR_INVALID_ARG;
    if (report && report->struct_size < 4)
        return FM_ERR_INVALID_ARG;
    fm_result r = fm__check_buffer(targets, stride);
    if (r != FM_OK)
        return r;
    for (uint32_t j = 0; j < s->t; j++) {
        const float *p = fm__at(targets, stride, j);
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2]))
            return FM_ERR_NOT_FINITE;
    }
    for (uint32_t c = 0; initial && c < s->n; c++)
        if (!isfinite(initial[c]))
            return FM_ERR_NOT_FINITE;

    for (uint32_t j = 0; j < s->t; j++) {
        const float *p = fm__at(targets, stride, j);
        for (int a = 0; a < 3; a++)
            s->given[3 * (size_t)j + a] = p[a];
    }
    /* The rest pose first, for the report's baseline (and the start when there is no other). */
    memset(s->x, 0, s->n * sizeof(double));
    fm__similarity_fit(NULL, NULL, NULL, 0, &s->pose); /* the identity */
    evaluate(s, s->x);
    align(s);
    double rest_fit = fit_error(s, NULL);
    if (initial) {
        for (uint32_t c = 0; c < s->n; c++) {
            double v = initial[c];
            s->x[c] = v < s->lower[c] ? s->lower[c] : v > s->upper[c] ? s->upper[c] : v;
        }
        evaluate(s, s->x);
        align(s);
    } else {
        for (uint32_t c = 0; c < s->n; c++) /* 0, or the bound nearest it */
            s->x[c] = s->lower[c] > 0.0 ? s->lower[c] : s->upper[c] < 0.0 ? s->upper[c] : 0.0;
        evaluate(s, s->x);
        align(s);
    }

    double e = energy(s, s->x);
    uint32_t iterations = 0;
    /* Alternating pose and values shrinks E by a steady share a turn, so that a relative stop
     * would not fire on targets the rig reaches exactly: below this floor E is rounding. */
    double floor = 1e-14 * rest_fit;
    while (iterations < s->max_iterations && e > floor) {
        double before = e;
        int turned = turning(s);
        e = step(s, e);
        iterations++;
        if (s->flags & FM_SOLVE_ALIGN) {
            align(s);
            e = energy(s, s->x);
        } else if (!nonlinear(s, turned)) {
            break; /* the model was E itself: its minimiser is the answer */
        }
        if (before - e <= s->tolerance * before)
            break;
    }
    double worst;
    double fit = fit_error(s, &worst);
    for (uint32_t c = 0; c < s->n; c++)
        out[c] = (float)s->x[c];
    if (report)
        report_write(s, iterations, fit, worst, rest_fit, report);
    return FM_OK;
}
