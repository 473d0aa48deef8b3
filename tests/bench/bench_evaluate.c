/* bench_evaluate: how long fm_muscles_evaluate takes for one frame, against what a program
 * would do without it.
 *
 * Three cases, each in both combine modes:
 *  - waters: Keith Waters' geoface face (478 vertices once mirrored) with its 18 muscles at the
 *    Happiness row of expression-macros.dat, when the reference data folder is present;
 *  - builtin: the built-in face (2682 vertices) and its default rig of 33 muscles at the
 *    happiness expression, strides 12 and 32;
 *  - synthetic: a 250 x 200 grid (exactly 50,000 vertices) under 64 muscles of mixed kinds,
 *    at fixed non-zero activations, with output strides 12 (packed xyz) and 32 (xyz in an
 *    interleaved position/normal/uv vertex).
 * Every figure is the median (and minimum) over --runs timed calls of one frame each, after a
 * warm-up, with the output buffer hot in cache. Beside each frame it times, in the same loop, a
 * baseline: the same call with every activation 0, which only copies the rest pose out, so the
 * cost per (muscle, vertex) pair can be read net of that copy (and of the timer's own cost,
 * which both figures include).
 *
 * Every configuration (case, mode, stride) is timed in five variants, in the same process:
 *  - library: fm_muscles_evaluate on the layer as built (the kernel the CPU gets);
 *  - scalar: the same layer built with FM_KERNEL=scalar in the environment (the reference);
 *  - naive_1995: every active muscle visits every vertex of an array of structs, testing its
 *    side, box and reach there and evaluating the seed's formula (libm's cosine);
 *  - dense_morph: the layer baked into one dense delta array per muscle (its frame at
 *    activation 1 alone, minus rest), frame = rest + sum t_i * delta_i over every vertex;
 *  - sparse_morph: the same deltas for the vertices that move only, an index and xyz each.
 * Baked targets reproduce displacement muscles in additive mode exactly (up to rounding);
 * rotations (jaw, lids) become straight-line moves and a sequential layer's muscles stop
 * seeing each other, so there the difference from the library is printed but is a model
 * difference, not an error (marked *).
 *
 * After them comes the crowd case of bench_crowd (tests/bench/crowd.c), with --crowd-faces faces
 * (64 by default; 0 leaves it out) and --runs / 20 passes of 60 frames.
 *
 * A program that prints figures, not a test: it never fails on timing. It uses only the public
 * header, so it doubles as an example of building meshes and muscle layers by hand. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The Waters case uses the geoface loaders, which the header declares as experimental. */
#define FM_EXPERIMENTAL
#include "facemuscle/facemuscle.h"

#include "bench_json.h"
#include "bench_timer.h"
#include "crowd.h"

#define DEFAULT_RUNS 201u
#define DEFAULT_WARMUP 20u

/* The synthetic face: a grid of GRID_W x GRID_H vertices one unit apart, under MUSCLES_W x
 * MUSCLES_H muscles, one centred in each cell of a coarser grid. */
#define GRID_W 250u
#define GRID_H 200u
#define MUSCLES_W 8u
#define MUSCLES_H 8u
#define SYNTH_MUSCLES (MUSCLES_W * MUSCLES_H)

#define MAX_ROWS 24u
#define DEFAULT_NAIVE_RUNS 21u
#define DEFAULT_CROWD_FACES 64u
#define NAIVE_PI 3.14159265358979323846f
#define PATH_SIZE 4096

typedef struct options {
    uint32_t runs;
    uint32_t warmup;
    uint32_t naive_runs; /* the 1995-style loop is slow: at most this many runs of it */
    uint32_t crowd_faces; /* 0: no crowd case */
    int json;
    const char *facedata; /* NULL: no data folder known */
} options;

/* One timed configuration: a layer (one combine mode) and an output stride. */
typedef struct result_row {
    const char *variant; /* library, scalar, naive_1995, dense_morph, sparse_morph */
    const char *kernel;  /* the layer's kernel (library and scalar), else NULL */
    const char *mode;
    uint32_t stride;
    uint32_t runs;
    uint64_t pairs_visited; /* what this variant touches: (muscle or target, vertex) pairs */
    double max_diff;        /* largest coordinate difference from the library's frame */
    int exact;              /* the same model as the library (only rounding may differ) */
    double frame_median_ns, frame_min_ns;
    double rest_median_ns, rest_min_ns;
    double checksum; /* sum of every output coordinate of the last frame */
    double max_move; /* largest distance a vertex moved from rest in that frame */
    /* The layer's own counts: a sequential layer visits more vertices than an additive one,
     * since a muscle must also reach the vertices that earlier muscles can push toward it. */
    uint64_t pairs_active, pairs_all;
    uint32_t reach_min, reach_max;
} result_row;

typedef struct bench_case {
    const char *name;
    const char *what;
    int skipped;
    char reason[PATH_SIZE + 128];
    uint32_t vertices;
    uint32_t muscles;
    uint32_t active;       /* muscles whose clamped activation is non-zero */
    uint64_t pairs_active; /* (muscle, vertex) pairs of those muscles: the pairs a frame touches */
    uint64_t pairs_all;    /* fm_muscles_info.pair_count: the pairs with every muscle active */
    uint32_t reach_min, reach_max; /* fewest and most vertices one active muscle can move */
    /* (the four above describe the layer measured last; each row keeps its own copy) */
    uint32_t row_count;
    result_row rows[MAX_ROWS];
} bench_case;

static volatile double sink; /* where each timed frame leaves a trace, so none can be skipped */

/* ---- small helpers ------------------------------------------------------------------------ */

static const char *mode_name(int32_t mode)
{
    return mode == FM_COMBINE_ADDITIVE ? "additive" : "sequential";
}

static void print_error(const char *what, const fm_error *err)
{
    fprintf(stderr, "bench_evaluate: %s: %s\n", what,
            err->message[0] ? err->message : fm_result_string(err->code));
}

/* What a layer holds, and the mesh's vertex count. */
static fm_muscles_info layer_info(const fm_muscles *layer, uint32_t *out_vertices)
{
    fm_muscles_info info = {.struct_size = sizeof info};
    fm_mesh_info mesh = {.struct_size = sizeof mesh};
    fm_muscles_get_info(layer, &info);
    fm_mesh_get_info(info.mesh, &mesh);
    *out_vertices = mesh.vertex_count;
    return info;
}

/* The activation a frame actually uses: clamped to the muscle's range, as evaluation does; and
 * in *out_reach how many vertices the muscle can move. */
static float effective_activation(const fm_muscles *layer, uint32_t muscle, float a,
                                  uint32_t *out_reach)
{
    fm_muscle_desc d = {.struct_size = sizeof d};
    *out_reach = 0;
    if (fm_muscles_get_muscle(layer, muscle, &d, out_reach) != FM_OK)
        return 0.0f;
    return a < d.min_activation ? d.min_activation : a > d.max_activation ? d.max_activation : a;
}

/* Copies the counts of the layer just measured into its result row. */
static void keep_counts(const bench_case *c, result_row *r)
{
    r->pairs_active = c->pairs_active;
    r->pairs_all = c->pairs_all;
    r->reach_min = c->reach_min;
    r->reach_max = c->reach_max;
}

/* Fills the case's muscle and pair counts from a layer and the activations it will run. */
static void count_active(bench_case *c, const fm_muscles *layer, const float *activations)
{
    fm_muscles_info info = layer_info(layer, &c->vertices);
    c->muscles = info.muscle_count;
    c->pairs_all = info.pair_count;
    c->active = 0;
    c->pairs_active = 0;
    c->reach_min = UINT32_MAX;
    c->reach_max = 0;
    for (uint32_t i = 0; i < c->muscles; i++) {
        uint32_t reach;
        if (effective_activation(layer, i, activations[i], &reach) != 0.0f) {
            c->active++;
            c->pairs_active += reach;
            c->reach_min = reach < c->reach_min ? reach : c->reach_min;
            c->reach_max = reach > c->reach_max ? reach : c->reach_max;
        }
    }
    if (c->active == 0)
        c->reach_min = 0;
}

/* ---- the baselines: what the same frame costs without the library ------------------------ */

/* The 1995-style loop: every active muscle visits every vertex of an array of structs (the
 * caller's vertex buffer), testing side, box and reach per vertex and evaluating the seed's
 * formula there, as the library's kernels define it. Per muscle it keeps only what a program
 * of the time would also precompute once: the derived constants and a dense weight map. */
typedef struct naive_muscle {
    fm_muscle_desc d;
    float dir[3];      /* linear: target - origin; Waters: head - tail */
    float dir_length;  /* Waters */
    float cos_zone;    /* Waters */
    int box_is_group;  /* a rotation over a weight group turns the group, wherever it is */
    const float *weight; /* per vertex: the group's weight (0 outside), the rotation's falloff
                            at rest, or 1 */
} naive_muscle;

typedef struct naive_rig {
    int32_t mode;
    uint32_t vertices, count;
    const float *rest; /* packed xyz */
    naive_muscle *muscles;
    float *weights; /* count x vertices */
} naive_rig;

typedef struct vec3 {
    float x, y, z;
} vec3;

/* The seed's falloff, (1 + cos(pi d / R)) / 2 inside R, 0 beyond. */
static float naive_falloff(float d, float radius)
{
    return d < radius ? 0.5f * (1.0f + cosf(NAIVE_PI * d / radius)) : 0.0f;
}

static void naive_destroy(naive_rig *n)
{
    free(n->muscles);
    free(n->weights);
    memset(n, 0, sizeof *n);
}

/* Returns 0, or 1 after printing an error. */
static int naive_build(const fm_muscles *layer, const float *rest, naive_rig *n)
{
    fm_muscles_info info = layer_info(layer, &n->vertices);
    n->mode = info.mode;
    n->count = info.muscle_count;
    n->rest = rest;
    n->muscles = calloc(n->count ? n->count : 1, sizeof *n->muscles);
    n->weights = malloc(((size_t)n->count * n->vertices + 1) * sizeof *n->weights);
    if (!n->muscles || !n->weights) {
        fprintf(stderr, "bench_evaluate: out of memory\n");
        naive_destroy(n);
        return 1;
    }
    for (uint32_t i = 0; i < n->count; i++) {
        naive_muscle *m = &n->muscles[i];
        m->d.struct_size = sizeof m->d;
        fm_muscles_get_muscle(layer, i, &m->d, NULL);
        float *w = n->weights + (size_t)i * n->vertices;
        m->weight = w;
        for (int k = 0; k < 3; k++)
            m->dir[k] = m->d.kind == FM_MUSCLE_WATERS ? m->d.origin[k] - m->d.target[k]
                                                      : m->d.target[k] - m->d.origin[k];
        m->dir_length = sqrtf(m->dir[0] * m->dir[0] + m->dir[1] * m->dir[1] +
                              m->dir[2] * m->dir[2]);
        m->cos_zone = (float)cos((double)m->d.zone_degrees * NAIVE_PI / 180.0);
        m->box_is_group = m->d.kind == FM_MUSCLE_ROTATION && m->d.weight_group != NULL;
        uint32_t g;
        fm_vertex_group_desc group = {0};
        if (m->d.weight_group && fm_mesh_find_group(info.mesh, m->d.weight_group, &g) == FM_OK)
            fm_mesh_get_group(info.mesh, g, &group);
        for (uint32_t v = 0; v < n->vertices; v++) {
            const float *p = rest + (size_t)v * 3;
            float dx = p[0] - m->d.origin[0], dy = p[1] - m->d.origin[1],
                  dz = p[2] - m->d.origin[2];
            w[v] = m->d.weight_group ? 0.0f
                   : m->d.kind == FM_MUSCLE_ROTATION
                       ? naive_falloff(sqrtf(dx * dx + dy * dy + dz * dz), m->d.radius)
                       : 1.0f;
        }
        for (uint32_t k = 0; k < group.count; k++)
            w[group.vertices[k]] = group.weights ? group.weights[k] : 1.0f;
    }
    return 0;
}

static int naive_in_box(const fm_muscle_desc *d, const vec3 *p)
{
    return p->x >= d->box_min[0] && p->x <= d->box_max[0] && p->y >= d->box_min[1] &&
           p->y <= d->box_max[1] && p->z >= d->box_min[2] && p->z <= d->box_max[2];
}

static float clamp_activation(const fm_muscle_desc *d, float a)
{
    return a < d->min_activation ? d->min_activation : a > d->max_activation ? d->max_activation : a;
}

/* One muscle at activation t on one vertex: p is the point the formula sees (rest in additive
 * mode, the current position in sequential mode); the result is added to *o. */
static void naive_vertex(const naive_muscle *m, float t, float w, const vec3 *p, vec3 *o)
{
    const fm_muscle_desc *d = &m->d;
    float dx = p->x - d->origin[0], dy = p->y - d->origin[1], dz = p->z - d->origin[2];
    switch (d->kind) {
    case FM_MUSCLE_LINEAR: {
        float f = naive_falloff(sqrtf(dx * dx + dy * dy + dz * dz), d->radius) * t * w;
        o->x += f * m->dir[0];
        o->y += f * m->dir[1];
        o->z += f * m->dir[2];
        break;
    }
    case FM_MUSCLE_PINCH: {
        float dist = sqrtf(dx * dx + dy * dy + dz * dz);
        if (dist < d->radius) {
            float f = t * w / (dist + 1.0f);
            o->x += f * (d->target[0] - p->x);
            o->y += f * (d->target[1] - p->y);
            o->z += f * (d->target[2] - p->z);
        }
        break;
    }
    case FM_MUSCLE_SPHINCTER: {
        float f = naive_falloff(sqrtf(dx * dx + dy * dy + dz * dz), d->radius) * t * w;
        o->x += f * d->gain[0] * (d->target[0] - p->x);
        o->y += f * d->gain[1] * (d->target[1] - p->y);
        o->z += f * d->gain[2] * (d->target[2] - p->z);
        break;
    }
    case FM_MUSCLE_WATERS: {
        float vb[3] = {p->x - d->target[0], p->y - d->target[1], p->z - d->target[2]};
        float dist = sqrtf(vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]);
        if (dist <= 0.0f || dist > d->fall_end)
            break;
        float cosa = (m->dir[0] * vb[0] + m->dir[1] * vb[1] + m->dir[2] * vb[2]) /
                     (m->dir_length * dist);
        if (!(cosa >= m->cos_zone))
            break;
        float cosv = t * w * (1.0f - cosa / m->cos_zone);
        float fall = dist < d->fall_start ? 1.0f
                                          : cosf((dist - d->fall_start) /
                                                 (d->fall_end - d->fall_start) * (NAIVE_PI / 2));
        o->x += vb[0] * cosv * fall;
        o->y += vb[1] * cosv * fall;
        o->z += vb[2] * cosv * fall;
        break;
    }
    case FM_MUSCLE_ROTATION: { /* Rodrigues' formula about the axis through the pivot */
        float angle = w * t * d->angle_per_unit, c = cosf(angle), s = sinf(angle);
        const float *k = d->axis;
        float v[3] = {p->x - d->pivot[0], p->y - d->pivot[1], p->z - d->pivot[2]};
        float kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
        float cr[3] = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2],
                       k[0] * v[1] - k[1] * v[0]};
        float q[3];
        for (int i = 0; i < 3; i++)
            q[i] = d->pivot[i] + v[i] * c + cr[i] * s + k[i] * kv * (1.0f - c);
        o->x += q[0] - p->x;
        o->y += q[1] - p->y;
        o->z += q[2] - p->z;
        break;
    }
    default: break;
    }
}

static int naive_frame(const void *ctx, const float *activations, float *out, uint32_t stride)
{
    const naive_rig *n = ctx;
    uint32_t step = stride / 4;
    for (uint32_t v = 0; v < n->vertices; v++)
        memcpy(out + (size_t)v * step, n->rest + (size_t)v * 3, 3 * sizeof(float));
    for (uint32_t i = 0; i < n->count; i++) {
        const naive_muscle *m = &n->muscles[i];
        float t = clamp_activation(&m->d, activations[i]);
        if (t == 0.0f)
            continue;
        for (uint32_t v = 0; v < n->vertices; v++) {
            vec3 *o = (vec3 *)(void *)(out + (size_t)v * step);
            const vec3 *r = (const vec3 *)(const void *)(n->rest + (size_t)v * 3);
            if (m->d.side == FM_SIDE_LEFT && !(r->x >= m->d.side_plane_x))
                continue;
            if (m->d.side == FM_SIDE_RIGHT && !(r->x <= m->d.side_plane_x))
                continue;
            float w = m->weight[v];
            if (!(w > 0.0f))
                continue;
            if (n->mode == FM_COMBINE_ADDITIVE) {
                if (naive_in_box(&m->d, r))
                    naive_vertex(m, t, w, r, o);
            } else if (m->box_is_group || naive_in_box(&m->d, o)) {
                vec3 p = *o;
                naive_vertex(m, t, w, &p, o);
            }
        }
    }
    return 0;
}

/* Morph targets baked from a layer: target i = the frame at muscle i's reference activation
 * (1, or its range's end nearest 1) alone, minus rest. Exact for displacement muscles in
 * additive mode; rotations (jaw, lids) become straight-line moves, and a sequential layer's
 * interactions between muscles are lost. */
typedef struct morph_set {
    uint32_t vertices, count;
    const float *rest;  /* packed xyz */
    float *reference;   /* per muscle: the activation baked, 0 for no target */
    fm_muscle_desc *descs;
    float *dense;       /* count x (3 x vertices) */
    uint32_t *sparse_count;
    uint32_t **sparse_index;
    float **sparse_delta; /* xyz per moving vertex */
    uint64_t moving;      /* sum of sparse_count */
} morph_set;

static void morph_destroy(morph_set *s)
{
    for (uint32_t i = 0; s->sparse_index && i < s->count; i++) {
        free(s->sparse_index[i]);
        free(s->sparse_delta[i]);
    }
    free(s->reference);
    free(s->descs);
    free(s->dense);
    free(s->sparse_count);
    free(s->sparse_index);
    free(s->sparse_delta);
    memset(s, 0, sizeof *s);
}

/* Returns 0, or 1 after printing an error. */
static int morph_build(const fm_muscles *layer, const float *rest, morph_set *s)
{
    fm_muscles_info info = layer_info(layer, &s->vertices);
    uint32_t n = info.muscle_count;
    size_t floats = (size_t)s->vertices * 3;
    s->count = n;
    s->rest = rest;
    s->reference = calloc(n + 1, sizeof *s->reference);
    s->descs = calloc(n + 1, sizeof *s->descs);
    s->dense = malloc(((size_t)n * floats + 1) * sizeof *s->dense);
    s->sparse_count = calloc(n + 1, sizeof *s->sparse_count);
    s->sparse_index = calloc(n + 1, sizeof *s->sparse_index);
    s->sparse_delta = calloc(n + 1, sizeof *s->sparse_delta);
    float *act = calloc(n + 1, sizeof *act);
    float *frame = malloc((floats + 1) * sizeof *frame);
    int status = 1;
    if (!s->reference || !s->descs || !s->dense || !s->sparse_count || !s->sparse_index ||
        !s->sparse_delta || !act || !frame)
        goto oom;
    for (uint32_t i = 0; i < n; i++) {
        fm_muscle_desc *d = &s->descs[i];
        d->struct_size = sizeof *d;
        fm_muscles_get_muscle(layer, i, d, NULL);
        float ref = d->max_activation > 0.0f   ? (d->max_activation < 1.0f ? d->max_activation : 1.0f)
                    : d->min_activation < 0.0f ? (d->min_activation > -1.0f ? d->min_activation : -1.0f)
                                               : 0.0f;
        s->reference[i] = ref;
        float *delta = s->dense + (size_t)i * floats;
        act[i] = ref;
        if (fm_muscles_evaluate(layer, act, n, frame, 12) != FM_OK) {
            fprintf(stderr, "bench_evaluate: baking morph target %u failed\n", (unsigned)i);
            goto fail;
        }
        act[i] = 0.0f;
        uint32_t moving = 0;
        for (size_t j = 0; j < floats; j++)
            delta[j] = frame[j] - rest[j];
        for (uint32_t v = 0; v < s->vertices; v++)
            moving += delta[3 * v] != 0.0f || delta[3 * v + 1] != 0.0f || delta[3 * v + 2] != 0.0f;
        s->sparse_count[i] = moving;
        s->moving += moving;
        s->sparse_index[i] = malloc((moving + 1) * sizeof **s->sparse_index);
        s->sparse_delta[i] = malloc(((size_t)moving * 3 + 1) * sizeof **s->sparse_delta);
        if (!s->sparse_index[i] || !s->sparse_delta[i])
            goto oom;
        uint32_t k = 0;
        for (uint32_t v = 0; v < s->vertices; v++) {
            const float *dv = delta + 3 * (size_t)v;
            if (dv[0] == 0.0f && dv[1] == 0.0f && dv[2] == 0.0f)
                continue;
            s->sparse_index[i][k] = v;
            memcpy(s->sparse_delta[i] + 3 * (size_t)k, dv, 3 * sizeof(float));
            k++;
        }
    }
    status = 0;
    goto done;
oom:
    fprintf(stderr, "bench_evaluate: out of memory\n");
fail:
    morph_destroy(s);
done:
    free(act);
    free(frame);
    return status;
}

/* The weight of target i in a frame: the clamped activation over the baked one. */
static float morph_weight(const morph_set *s, uint32_t i, float a)
{
    return s->reference[i] != 0.0f ? clamp_activation(&s->descs[i], a) / s->reference[i] : 0.0f;
}

static void morph_rest(const morph_set *s, float *restrict out, uint32_t stride)
{
    if (stride == 12) {
        memcpy(out, s->rest, (size_t)s->vertices * 12);
        return;
    }
    uint32_t step = stride / 4;
    const float *restrict r = s->rest;
    for (uint32_t v = 0; v < s->vertices; v++) {
        out[(size_t)v * step] = r[3 * (size_t)v];
        out[(size_t)v * step + 1] = r[3 * (size_t)v + 1];
        out[(size_t)v * step + 2] = r[3 * (size_t)v + 2];
    }
}

/* frame = rest + sum t_i * delta_i over every vertex of every target with a non-zero weight. */
static int dense_frame(const void *ctx, const float *activations, float *restrict out,
                       uint32_t stride)
{
    const morph_set *s = ctx;
    size_t floats = (size_t)s->vertices * 3;
    uint32_t step = stride / 4;
    morph_rest(s, out, stride);
    for (uint32_t i = 0; i < s->count; i++) {
        float w = morph_weight(s, i, activations[i]);
        if (w == 0.0f)
            continue;
        const float *restrict d = s->dense + (size_t)i * floats;
        if (stride == 12) {
            for (size_t j = 0; j < floats; j++)
                out[j] += w * d[j];
        } else {
            for (uint32_t v = 0; v < s->vertices; v++) {
                float *restrict o = out + (size_t)v * step;
                o[0] += w * d[3 * (size_t)v];
                o[1] += w * d[3 * (size_t)v + 1];
                o[2] += w * d[3 * (size_t)v + 2];
            }
        }
    }
    return 0;
}

/* The same over each target's moving vertices only: an index and xyz per vertex. */
static int sparse_frame(const void *ctx, const float *activations, float *restrict out,
                        uint32_t stride)
{
    const morph_set *s = ctx;
    uint32_t step = stride / 4;
    morph_rest(s, out, stride);
    for (uint32_t i = 0; i < s->count; i++) {
        float w = morph_weight(s, i, activations[i]);
        if (w == 0.0f)
            continue;
        const uint32_t *restrict idx = s->sparse_index[i];
        const float *restrict d = s->sparse_delta[i];
        uint32_t count = s->sparse_count[i];
        for (uint32_t k = 0; k < count; k++) {
            float *restrict o = out + (size_t)idx[k] * step;
            o[0] += w * d[3 * (size_t)k];
            o[1] += w * d[3 * (size_t)k + 1];
            o[2] += w * d[3 * (size_t)k + 2];
        }
    }
    return 0;
}

/* The library's own path: a layer and its muscle count. */
typedef struct layer_ctx {
    const fm_muscles *layer;
    uint32_t count;
} layer_ctx;

static int library_frame(const void *ctx, const float *activations, float *out, uint32_t stride)
{
    const layer_ctx *l = ctx;
    fm_result r = fm_muscles_evaluate(l->layer, activations, l->count, out, stride);
    if (r != FM_OK)
        fprintf(stderr, "bench_evaluate: fm_muscles_evaluate: %s\n", fm_result_string(r));
    return r != FM_OK;
}

/* ---- measuring ---------------------------------------------------------------------------- */

typedef int (*frame_fn)(const void *ctx, const float *activations, float *out, uint32_t stride);

/* Times `runs` frames of fn at `activations` into a buffer of the given stride, each preceded
 * by a baseline frame at all-zero activations, after `warmup` untimed pairs. rest: the rest
 * pose, packed xyz, for the distance moved. The last frame is left in `last`, packed xyz.
 * Returns 0, or 1 after printing an error. */
static int measure(frame_fn fn, const void *ctx, uint32_t vertices, const float *activations,
                   const float *zeros, const float *rest, uint32_t stride, uint32_t runs,
                   uint32_t warmup, result_row *row, float *last)
{
    size_t floats = (size_t)vertices * (stride / 4);
    float *out = calloc(floats > 0 ? floats : 1, sizeof *out);
    double *frame = malloc(runs * sizeof *frame);
    double *base = malloc(runs * sizeof *base);
    int status = 1;
    if (!out || !frame || !base) {
        fprintf(stderr, "bench_evaluate: out of memory\n");
        goto cleanup;
    }
    /* A vertex whose coordinates each frame leaves in `sink`: the middle one. */
    const float *probe = out + (size_t)(vertices / 2) * (stride / 4);

    for (uint32_t k = 0; k < warmup + runs; k++) {
        uint64_t t0 = now_ns();
        int bad = fn(ctx, zeros, out, stride);
        uint64_t t1 = now_ns();
        if (bad)
            goto cleanup;
        sink += probe[0];
        uint64_t t2 = now_ns();
        bad = fn(ctx, activations, out, stride);
        uint64_t t3 = now_ns();
        if (bad)
            goto cleanup;
        sink += probe[0] + probe[1] + probe[2];
        if (k >= warmup) {
            base[k - warmup] = (double)(t1 - t0);
            frame[k - warmup] = (double)(t3 - t2);
        }
    }

    /* out now holds the last frame. */
    double sum = 0.0, max_move2 = 0.0;
    for (uint32_t i = 0; i < vertices; i++) {
        const float *p = out + (size_t)i * (stride / 4);
        const float *q = rest + (size_t)i * 3;
        double dx = (double)p[0] - q[0], dy = (double)p[1] - q[1], dz = (double)p[2] - q[2];
        double d2 = dx * dx + dy * dy + dz * dz;
        sum += (double)p[0] + (double)p[1] + (double)p[2];
        if (d2 > max_move2)
            max_move2 = d2;
        memcpy(last + (size_t)i * 3, p, 3 * sizeof(float));
    }
    row->stride = stride;
    row->runs = runs;
    row->checksum = sum;
    row->max_move = sqrt(max_move2);
    row->frame_median_ns = median(frame, runs);
    row->frame_min_ns = frame[0];
    row->rest_median_ns = median(base, runs);
    row->rest_min_ns = base[0];
    status = 0;

cleanup:
    free(out);
    free(frame);
    free(base);
    return status;
}

/* Largest coordinate difference between two packed frames. */
static double max_difference(const float *a, const float *b, uint32_t vertices)
{
    double m = 0.0;
    for (size_t j = 0; j < (size_t)vertices * 3; j++) {
        double d = fabs((double)a[j] - b[j]);
        if (!(d <= m)) /* also keeps a NaN */
            m = d;
    }
    return m;
}

/* FM_KERNEL=scalar in the environment while a scalar layer is built, and back afterwards. */
static char *saved_kernel;
static int had_kernel;

static void force_scalar_begin(void)
{
    const char *old = getenv("FM_KERNEL");
    had_kernel = old != NULL;
    saved_kernel = old ? strdup(old) : NULL;
    setenv("FM_KERNEL", "scalar", 1);
}

static void force_scalar_end(void)
{
    if (had_kernel && saved_kernel)
        setenv("FM_KERNEL", saved_kernel, 1);
    else
        unsetenv("FM_KERNEL");
    free(saved_kernel);
    saved_kernel = NULL;
}

static const char *kernel_of(const fm_muscles *layer)
{
    fm_muscles_info info = {.struct_size = sizeof info};
    fm_muscles_get_info(layer, &info);
    return info.kernel ? info.kernel : "unknown";
}

/* Every way of computing one layer's frame: the library's layer, the same layer built with the
 * scalar kernels, and the baselines built from the first. */
typedef struct variants {
    layer_ctx library, scalar;
    const char *library_kernel, *scalar_kernel;
    naive_rig naive;
    morph_set morph;
    int rotation_active; /* an active rotation muscle: baked targets are linearised there */
    int32_t mode;
} variants;

static void variants_destroy(variants *v)
{
    naive_destroy(&v->naive);
    morph_destroy(&v->morph);
}

/* Returns 0, or 1 after printing an error. */
static int variants_build(variants *v, const fm_muscles *layer, const fm_muscles *scalar,
                          const float *activations, const float *rest)
{
    uint32_t vertices;
    memset(v, 0, sizeof *v);
    fm_muscles_info info = layer_info(layer, &vertices);
    v->mode = info.mode;
    v->library.layer = layer;
    v->library.count = info.muscle_count;
    v->scalar.layer = scalar;
    v->scalar.count = info.muscle_count;
    v->library_kernel = kernel_of(layer);
    v->scalar_kernel = kernel_of(scalar);
    if (naive_build(layer, rest, &v->naive) != 0 || morph_build(layer, rest, &v->morph) != 0) {
        variants_destroy(v);
        return 1;
    }
    for (uint32_t i = 0; i < info.muscle_count; i++)
        if (v->morph.descs[i].kind == FM_MUSCLE_ROTATION &&
            clamp_activation(&v->morph.descs[i], activations[i]) != 0.0f)
            v->rotation_active = 1;
    return 0;
}

enum { VARIANT_COUNT = 5 };
static const char *const VARIANT_NAMES[VARIANT_COUNT] = {"library", "scalar", "naive_1995",
                                                         "dense_morph", "sparse_morph"};

/* Times every variant at one stride into the case's next rows. Returns 0, or 1 after printing
 * an error. */
static int measure_variants(bench_case *c, variants *v, const float *activations,
                            const float *zeros, const float *rest, uint32_t stride,
                            const options *opt)
{
    uint32_t vertices = v->naive.vertices;
    float *reference = malloc(((size_t)vertices * 3 + 1) * sizeof *reference);
    float *last = malloc(((size_t)vertices * 3 + 1) * sizeof *last);
    int status = 1;
    if (!reference || !last) {
        fprintf(stderr, "bench_evaluate: out of memory\n");
        goto cleanup;
    }
    uint32_t active_targets = 0;
    uint64_t sparse_pairs = 0;
    for (uint32_t i = 0; i < v->morph.count; i++)
        if (morph_weight(&v->morph, i, activations[i]) != 0.0f) {
            active_targets++;
            sparse_pairs += v->morph.sparse_count[i];
        }
    for (int k = 0; k < VARIANT_COUNT; k++) {
        if (c->row_count >= MAX_ROWS) {
            fprintf(stderr, "bench_evaluate: too many rows\n");
            goto cleanup;
        }
        result_row *row = &c->rows[c->row_count];
        memset(row, 0, sizeof *row);
        frame_fn fn;
        const void *ctx;
        uint32_t runs = opt->runs, warmup = opt->warmup;
        switch (k) {
        case 0: fn = library_frame; ctx = &v->library; row->kernel = v->library_kernel;
            row->pairs_visited = c->pairs_active; row->exact = 1; break;
        case 1: fn = library_frame; ctx = &v->scalar; row->kernel = v->scalar_kernel;
            row->pairs_visited = c->pairs_active; row->exact = 1; break;
        case 2: fn = naive_frame; ctx = &v->naive;
            runs = runs < opt->naive_runs ? runs : opt->naive_runs;
            warmup = warmup < 2 ? warmup : 2;
            row->pairs_visited = (uint64_t)c->active * vertices; row->exact = 1; break;
        case 3: fn = dense_frame; ctx = &v->morph;
            row->pairs_visited = (uint64_t)active_targets * vertices;
            row->exact = v->mode == FM_COMBINE_ADDITIVE && !v->rotation_active; break;
        default: fn = sparse_frame; ctx = &v->morph; row->pairs_visited = sparse_pairs;
            row->exact = v->mode == FM_COMBINE_ADDITIVE && !v->rotation_active; break;
        }
        row->variant = VARIANT_NAMES[k];
        row->mode = mode_name(v->mode);
        if (measure(fn, ctx, vertices, activations, zeros, rest, stride, runs, warmup, row,
                    k == 0 ? reference : last) != 0)
            goto cleanup;
        row->max_diff = k == 0 ? 0.0 : max_difference(reference, last, vertices);
        keep_counts(c, row);
        c->row_count++;
    }
    status = 0;
cleanup:
    free(reference);
    free(last);
    return status;
}

/* ---- the Waters face ---------------------------------------------------------------------- */

/* 1 when path names a readable file; else 0 with the reason in `why`. */
static int readable(const char *path, char *why, size_t why_size)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        if (snprintf(why, why_size, "%s: %s", path, strerror(errno)) < 0)
            why[0] = '\0';
        return 0;
    }
    fclose(f);
    return 1;
}

/* Returns 0 on success or skip (c->skipped says which), 1 after printing an error. */
static int bench_waters(const options *opt, bench_case *c)
{
    static const char *const files[] = {"faceline.dat", "index.dat", "muscle.dat",
                                        "expression-macros.dat"};
    static const int32_t modes[] = {FM_COMBINE_ADDITIVE, FM_COMBINE_SEQUENTIAL};
    char paths[4][PATH_SIZE];
    fm_error err;
    fm_mesh *mesh = NULL;
    fm_activation_table *table = NULL;
    fm_muscles *layer = NULL, *scalar = NULL;
    float *rest = NULL, *zeros = NULL;
    int status = 1;

    memset(c, 0, sizeof *c);
    c->name = "waters";
    c->what = "geoface face, Happiness";
    if (!opt->facedata) {
        c->skipped = 1;
        snprintf(c->reason, sizeof c->reason,
                 "no data folder: built without FM_FACEDATA_DIR and no --facedata given");
        return 0;
    }
    for (int i = 0; i < 4; i++) {
        int len = snprintf(paths[i], PATH_SIZE, "%s/waters/%s", opt->facedata, files[i]);
        if (len < 0 || len >= PATH_SIZE) {
            c->skipped = 1;
            snprintf(c->reason, sizeof c->reason, "the data folder's path is too long");
            return 0;
        }
        if (!readable(paths[i], c->reason, sizeof c->reason)) {
            c->skipped = 1;
            return 0;
        }
    }

    if (fm_waters_load_face(paths[0], paths[1], NULL, &mesh, &err) != FM_OK) {
        print_error("fm_waters_load_face", &err);
        goto cleanup;
    }
    if (fm_waters_load_expressions(paths[3], 18, NULL, &table, &err) != FM_OK) {
        print_error("fm_waters_load_expressions", &err);
        goto cleanup;
    }
    uint32_t row;
    if (fm_activation_table_find(table, "Happiness", &row) != FM_OK) {
        fprintf(stderr, "bench_evaluate: %s has no row named Happiness\n", paths[3]);
        goto cleanup;
    }
    const char *row_name;
    const float *happiness;
    fm_activation_table_info rows = {.struct_size = sizeof rows};
    fm_mesh_info info = {.struct_size = sizeof info};
    fm_activation_table_get_row(table, row, &row_name, &happiness);
    fm_activation_table_get_info(table, &rows);
    fm_mesh_get_info(mesh, &info);
    rest = malloc((size_t)info.vertex_count * 3 * sizeof *rest);
    zeros = calloc(rows.width, sizeof *zeros);
    if (!rest || !zeros) {
        fprintf(stderr, "bench_evaluate: out of memory\n");
        goto cleanup;
    }
    fm_mesh_get_positions(mesh, rest, 12);

    for (int m = 0; m < 2; m++) {
        fm_waters_desc wd;
        fm_waters_desc_default(&wd);
        wd.mode = modes[m];
        if (fm_waters_load_muscles(mesh, paths[2], &wd, &layer, &err) != FM_OK) {
            print_error("fm_waters_load_muscles", &err);
            goto cleanup;
        }
        force_scalar_begin();
        fm_result made = fm_waters_load_muscles(mesh, paths[2], &wd, &scalar, &err);
        force_scalar_end();
        if (made != FM_OK) {
            print_error("fm_waters_load_muscles (scalar)", &err);
            goto cleanup;
        }
        uint32_t vertices;
        uint32_t muscles = layer_info(layer, &vertices).muscle_count;
        if (muscles != rows.width) {
            fprintf(stderr, "bench_evaluate: %s has %u muscles but %s rows have %u values\n",
                    paths[2], (unsigned)muscles, paths[3], (unsigned)rows.width);
            goto cleanup;
        }
        count_active(c, layer, happiness);
        variants v;
        if (variants_build(&v, layer, scalar, happiness, rest) != 0)
            goto cleanup;
        int bad = measure_variants(c, &v, happiness, zeros, rest, 12, opt);
        variants_destroy(&v);
        if (bad)
            goto cleanup;
        fm_muscles_destroy(layer);
        fm_muscles_destroy(scalar);
        layer = scalar = NULL;
    }
    status = 0;

cleanup:
    fm_muscles_destroy(layer);
    fm_muscles_destroy(scalar);
    fm_activation_table_destroy(table);
    fm_mesh_destroy(mesh);
    free(rest);
    free(zeros);
    return status;
}

/* ---- the synthetic face ------------------------------------------------------------------- */

/* A gentle dome, bulging towards the viewer (+Z), so that every muscle sees a curved surface. */
static float surface_z(float x, float y) { return -0.0015f * (x * x + y * y); }

/* Rest position of grid vertex (i, j), centred on the origin. */
static void grid_point(float i, float j, float p[3])
{
    p[0] = i - 0.5f * (float)(GRID_W - 1);
    p[1] = j - 0.5f * (float)(GRID_H - 1);
    p[2] = surface_z(p[0], p[1]);
}

static fm_result build_grid(fm_mesh **out, fm_error *err)
{
    uint32_t vertex_count = GRID_W * GRID_H;
    uint32_t triangle_count = 2 * (GRID_W - 1) * (GRID_H - 1);
    float *positions = malloc((size_t)vertex_count * 3 * sizeof *positions);
    uint32_t *indices = malloc((size_t)triangle_count * 3 * sizeof *indices);
    fm_result r;
    *out = NULL;
    if (!positions || !indices) {
        r = FM_ERR_OUT_OF_MEMORY;
        snprintf(err->message, sizeof err->message, "out of memory");
        err->code = r;
        goto cleanup;
    }
    for (uint32_t j = 0; j < GRID_H; j++)
        for (uint32_t i = 0; i < GRID_W; i++)
            grid_point((float)i, (float)j, positions + ((size_t)j * GRID_W + i) * 3);
    uint32_t *t = indices;
    for (uint32_t j = 0; j + 1 < GRID_H; j++)
        for (uint32_t i = 0; i + 1 < GRID_W; i++) {
            uint32_t a = j * GRID_W + i, b = a + 1, c = a + GRID_W, d = c + 1;
            const uint32_t two[6] = {a, b, d, a, d, c}; /* counter-clockwise seen from +Z */
            memcpy(t, two, sizeof two);
            t += 6;
        }

    fm_mesh_desc desc;
    fm_mesh_desc_default(&desc);
    desc.vertex_count = vertex_count;
    desc.positions = positions;
    desc.position_stride = 12;
    desc.polygon_count = triangle_count;
    desc.indices = indices;
    desc.index_count = triangle_count * 3;
    r = fm_mesh_create(&desc, out, err);

cleanup:
    free(positions);
    free(indices);
    return r;
}

/* Muscle k of the synthetic set: kinds mixed by index (44 linear, 12 sphincter, 4 Waters,
 * 4 rotation), one per cell of an 8 x 8 layout, radii from 10 to 30 grid units (a few hundred
 * to a few thousand vertices each), directions turning by the golden angle. */
static void synthetic_muscle(uint32_t k, char *name, size_t name_size, fm_muscle_desc *d,
                             float *activation)
{
    uint32_t col = k % MUSCLES_W, row = k / MUSCLES_W;
    float ci = ((float)col + 0.5f) * (float)(GRID_W - 1) / (float)MUSCLES_W;
    float cj = ((float)row + 0.5f) * (float)(GRID_H - 1) / (float)MUSCLES_H;
    float radius = 10.0f + 20.0f * (float)((k * 5u) % 16u) / 15.0f;
    float angle = 2.39996323f * (float)k;
    float ux = cosf(angle), uy = sinf(angle);
    float centre[3];
    grid_point(ci, cj, centre);

    fm_muscle_kind kind;
    switch (k % 16u) {
    case 3:
    case 7:
    case 11: kind = FM_MUSCLE_SPHINCTER; break;
    case 13: kind = FM_MUSCLE_WATERS; break;
    case 15: kind = FM_MUSCLE_ROTATION; break;
    default: kind = FM_MUSCLE_LINEAR; break;
    }
    fm_muscle_desc_default(d, kind);
    static const char *const kind_names[] = {"",          "linear", "pinch",
                                             "sphincter", "waters", "rotation"};
    snprintf(name, name_size, "%s_%02u", kind_names[kind], (unsigned)k);
    d->name = name;
    for (int i = 0; i < 3; i++)
        d->origin[i] = d->target[i] = centre[i];
    d->radius = radius;

    switch (kind) {
    case FM_MUSCLE_LINEAR: /* pulls its patch 2.5 units along the surface, a little outwards */
        d->target[0] += 2.5f * ux;
        d->target[1] += 2.5f * uy;
        d->target[2] += 0.5f;
        break;
    case FM_MUSCLE_SPHINCTER: /* contracts towards its centre, mostly in the surface's plane */
        d->gain[0] = d->gain[1] = 0.25f;
        d->gain[2] = 0.05f;
        break;
    case FM_MUSCLE_WATERS: { /* head at the centre, tail one radius back, zone 40 degrees */
        float tail[3];
        grid_point(ci - radius * ux, cj - radius * uy, tail);
        for (int i = 0; i < 3; i++)
            d->target[i] = tail[i];
        d->target[2] -= 1.0f;
        d->fall_start = radius;
        d->fall_end = 2.0f * radius;
        d->zone_degrees = 40.0f;
        break;
    }
    case FM_MUSCLE_ROTATION: /* a jaw-like hinge behind the surface, about the x axis */
        d->pivot[0] = centre[0];
        d->pivot[1] = centre[1] + radius;
        d->pivot[2] = centre[2] - 10.0f;
        d->axis[0] = 1.0f;
        d->axis[1] = d->axis[2] = 0.0f;
        d->angle_per_unit = 0.15f;
        break;
    default: break;
    }
    *activation = 0.25f + 0.75f * (float)((k * 11u) % 64u) / 63.0f; /* in [0.25, 1] */
}

/* Returns 0 on success, 1 after printing an error. */
static int bench_synthetic(const options *opt, bench_case *c)
{
    static const int32_t modes[] = {FM_COMBINE_ADDITIVE, FM_COMBINE_SEQUENTIAL};
    static const uint32_t strides[] = {12, 32};
    char names[SYNTH_MUSCLES][24];
    fm_muscle_desc descs[SYNTH_MUSCLES];
    float activations[SYNTH_MUSCLES], zeros[SYNTH_MUSCLES] = {0};
    fm_error err;
    fm_mesh *mesh = NULL;
    fm_muscles *layer = NULL, *scalar = NULL;
    float *rest = NULL;
    int status = 1;

    memset(c, 0, sizeof *c);
    c->name = "synthetic";
    c->what = "250 x 200 grid, 64 mixed muscles";
    if (build_grid(&mesh, &err) != FM_OK) {
        print_error("fm_mesh_create", &err);
        goto cleanup;
    }
    for (uint32_t k = 0; k < SYNTH_MUSCLES; k++)
        synthetic_muscle(k, names[k], sizeof names[k], &descs[k], &activations[k]);
    fm_mesh_info info = {.struct_size = sizeof info};
    fm_mesh_get_info(mesh, &info);
    rest = malloc((size_t)info.vertex_count * 3 * sizeof *rest);
    if (!rest) {
        fprintf(stderr, "bench_evaluate: out of memory\n");
        goto cleanup;
    }
    fm_mesh_get_positions(mesh, rest, 12);

    for (int m = 0; m < 2; m++) {
        fm_muscles_desc desc;
        fm_muscles_desc_default(&desc);
        desc.mode = modes[m];
        desc.muscles = descs;
        desc.muscle_count = SYNTH_MUSCLES;
        if (fm_muscles_create(mesh, &desc, &layer, &err) != FM_OK) {
            print_error("fm_muscles_create", &err);
            goto cleanup;
        }
        force_scalar_begin();
        fm_result made = fm_muscles_create(mesh, &desc, &scalar, &err);
        force_scalar_end();
        if (made != FM_OK) {
            print_error("fm_muscles_create (scalar)", &err);
            goto cleanup;
        }
        count_active(c, layer, activations);
        if (c->active != c->muscles) {
            fprintf(stderr, "bench_evaluate: only %u of the %u synthetic muscles are active\n",
                    (unsigned)c->active, (unsigned)c->muscles);
            goto cleanup;
        }
        variants v;
        if (variants_build(&v, layer, scalar, activations, rest) != 0)
            goto cleanup;
        int bad = 0;
        for (int s = 0; s < 2 && !bad; s++)
            bad = measure_variants(c, &v, activations, zeros, rest, strides[s], opt);
        variants_destroy(&v);
        if (bad)
            goto cleanup;
        fm_muscles_destroy(layer);
        fm_muscles_destroy(scalar);
        layer = scalar = NULL;
    }
    status = 0;

cleanup:
    fm_muscles_destroy(layer);
    fm_muscles_destroy(scalar);
    fm_mesh_destroy(mesh);
    free(rest);
    return status;
}

/* ---- the built-in face ---------------------------------------------------------------------- */

/* The default rig at the happiness expression, through a face instance's resolved activations
 * (fm_face_evaluate is fm_muscles_evaluate on exactly these). */
static int bench_builtin(const options *opt, bench_case *c)
{
    static const int32_t modes[] = {FM_COMBINE_ADDITIVE, FM_COMBINE_SEQUENTIAL};
    static const uint32_t strides[] = {12, 32};
    fm_error err;
    fm_rig *rig = NULL, *scalar_rig = NULL;
    fm_expressions *expressions = NULL;
    fm_face *face = NULL;
    float *rest = NULL, *activations = NULL, *zeros = NULL;
    int status = 1;

    memset(c, 0, sizeof *c);
    c->name = "builtin";
    c->what = "the built-in face and default rig at happiness";
    for (int m = 0; m < 2; m++) {
        /* A rig of its own in each mode (the ready face is always additive). */
        fm_default_rig_desc rd;
        fm_default_rig_desc_default(&rd);
        rd.mode = modes[m];
        fm_face_desc fd;
        fm_face_desc_default(&fd);
        if (fm_rig_create_default(&rd, &rig, &err) != FM_OK ||
            fm_expressions_create(rig, NULL, &expressions, &err) != FM_OK) {
            print_error("the default rig", &err);
            goto cleanup;
        }
        force_scalar_begin();
        fm_result made = fm_rig_create_default(&rd, &scalar_rig, &err);
        force_scalar_end();
        if (made != FM_OK) {
            print_error("the default rig (scalar)", &err);
            goto cleanup;
        }
        fm_rig_info scalar_info = {.struct_size = sizeof scalar_info};
        fm_rig_get_info(scalar_rig, &scalar_info);
        fd.rig = rig;
        fd.expressions = expressions;
        if (fm_face_create(&fd, &face, &err) != FM_OK ||
            fm_face_set_expression(face, "happiness", 1.0f, &err) != FM_OK) {
            print_error("the face", &err);
            goto cleanup;
        }
        fm_rig_info info = {.struct_size = sizeof info};
        fm_rig_get_info(rig, &info);
        const fm_muscles *layer = info.muscles;
        uint32_t n = info.muscle_count, vertices = info.vertex_count;
        free(rest);
        free(activations);
        free(zeros);
        rest = malloc((size_t)vertices * 3 * sizeof *rest);
        activations = malloc(n * sizeof *activations);
        zeros = calloc(n, sizeof *zeros);
        if (!rest || !activations || !zeros) {
            fprintf(stderr, "bench_evaluate: out of memory\n");
            goto cleanup;
        }
        fm_mesh_get_positions(info.mesh, rest, 12);
        fm_face_get_activations(face, activations, n);
        count_active(c, layer, activations);
        variants v;
        if (variants_build(&v, layer, scalar_info.muscles, activations, rest) != 0)
            goto cleanup;
        int bad = 0;
        for (int s = 0; s < 2 && !bad; s++)
            bad = measure_variants(c, &v, activations, zeros, rest, strides[s], opt);
        variants_destroy(&v);
        if (bad)
            goto cleanup;
        fm_face_destroy(face);
        fm_expressions_destroy(expressions);
        fm_rig_destroy(rig);
        fm_rig_destroy(scalar_rig);
        face = NULL;
        expressions = NULL;
        rig = scalar_rig = NULL;
    }
    status = 0;

cleanup:
    fm_face_destroy(face);
    fm_expressions_destroy(expressions);
    fm_rig_destroy(rig);
    fm_rig_destroy(scalar_rig);
    free(rest);
    free(activations);
    free(zeros);
    return status;
}

/* ---- output ------------------------------------------------------------------------------- */

static double per_pair(double ns, uint64_t pairs) { return pairs > 0 ? ns / (double)pairs : NAN; }

/* Row k's median over that of the library row of its mode and stride (the first of its group). */
static double vs_library(const bench_case *c, uint32_t k)
{
    const result_row *lib = &c->rows[k - k % VARIANT_COUNT];
    return lib->frame_median_ns > 0.0 ? c->rows[k].frame_median_ns / lib->frame_median_ns : NAN;
}

static void print_table(const bench_case *cases, int count, const options *opt, double overhead)
{
    printf("libfacemuscle %s: fm_muscles_evaluate, one frame per timed call, "
           "%u runs after %u warm-up\n",
           fm_version_string(), (unsigned)opt->runs, (unsigned)opt->warmup);
    printf("clock: CLOCK_MONOTONIC; a pair of readings costs ~%.0f ns, included in every time;\n"
           "rest = the same call with all activations 0 (rest-pose copy only);\n"
           "net ns/pair = (frame - rest) / active pairs\n",
           overhead);
    for (int i = 0; i < count; i++) {
        const bench_case *c = &cases[i];
        printf("\n");
        if (c->skipped) {
            printf("%s: skipped (%s)\n", c->name, c->reason);
            continue;
        }
        printf("%s (%s): %u vertices, %u muscles, %u active\n", c->name, c->what,
               (unsigned)c->vertices, (unsigned)c->muscles, (unsigned)c->active);
        printf("  %-12s %-7s %-10s %6s %9s %12s %10s %10s %8s %9s %8s %10s %9s\n",
               "variant", "kernel", "mode", "stride", "pairs", "frame us", "(min)", "rest us",
               "ns/pair", "x library", "runs", "max diff", "max move");
        for (uint32_t k = 0; k < c->row_count; k++) {
            const result_row *r = &c->rows[k];
            printf("  %-12s %-7s %-10s %6u %9llu %12.3f %10.3f %10.3f %8.2f %9.2f %8u %10.3g%s "
                   "%9.4f\n",
                   r->variant, r->kernel ? r->kernel : "-", r->mode, (unsigned)r->stride,
                   (unsigned long long)r->pairs_visited, r->frame_median_ns / 1e3,
                   r->frame_min_ns / 1e3, r->rest_median_ns / 1e3,
                   per_pair(r->frame_median_ns, r->pairs_visited), vs_library(c, k),
                   (unsigned)r->runs, r->max_diff, r->exact ? " " : "*", r->max_move);
        }
        printf("  pairs: (muscle or target, vertex) pairs the variant visits; x library: its time\n"
               "  over the library's in the same mode and stride; max diff: largest coordinate\n"
               "  difference from the library's frame (*: a linearised model, not comparable)\n");
    }
    printf("\ncontrol sum of every timed frame: %.6g\n", sink);
}

/* A JSON number, or null for what JSON cannot hold. */
static void json_string(const char *s)
{
    putchar('"');
    for (; *s; s++) {
        unsigned char ch = (unsigned char)*s;
        if (ch == '"' || ch == '\\')
            printf("\\%c", ch);
        else if (ch < 0x20)
            printf("\\u%04x", ch);
        else
            putchar(ch);
    }
    putchar('"');
}

static void print_json(const bench_case *cases, int count, const options *opt, double overhead,
                       const crowd_options *crowd, const crowd_report *report)
{
    printf("{\"library\":");
    json_string(fm_version_string());
    printf(",\"clock\":\"CLOCK_MONOTONIC\",\"runs\":%u,\"warmup\":%u,", (unsigned)opt->runs,
           (unsigned)opt->warmup);
    json_number("timer_overhead_ns", overhead, ",");
    printf("\"cases\":[");
    for (int i = 0; i < count; i++) {
        const bench_case *c = &cases[i];
        printf("%s{\"name\":", i ? "," : "");
        json_string(c->name);
        if (c->skipped) {
            printf(",\"skipped\":true,\"reason\":");
            json_string(c->reason);
            printf("}");
            continue;
        }
        printf(",\"skipped\":false,\"description\":");
        json_string(c->what);
        printf(",\"vertices\":%u,\"muscles\":%u,\"active_muscles\":%u,\"results\":[",
               (unsigned)c->vertices, (unsigned)c->muscles, (unsigned)c->active);
        for (uint32_t k = 0; k < c->row_count; k++) {
            const result_row *r = &c->rows[k];
            printf("%s{\"variant\":\"%s\",\"kernel\":", k ? "," : "", r->variant);
            if (r->kernel)
                json_string(r->kernel);
            else
                printf("null");
            printf(",\"mode\":\"%s\",\"stride\":%u,\"runs\":%u,\"pairs_active\":%llu,"
                   "\"pairs_all\":%llu,\"pairs_per_muscle_min\":%u,\"pairs_per_muscle_max\":%u,"
                   "\"pairs_visited\":%llu,\"exact\":%s,",
                   r->mode, (unsigned)r->stride, (unsigned)r->runs,
                   (unsigned long long)r->pairs_active, (unsigned long long)r->pairs_all,
                   (unsigned)r->reach_min, (unsigned)r->reach_max,
                   (unsigned long long)r->pairs_visited, r->exact ? "true" : "false");
            json_number("frame_ns_median", r->frame_median_ns, ",");
            json_number("frame_ns_min", r->frame_min_ns, ",");
            json_number("rest_ns_median", r->rest_median_ns, ",");
            json_number("rest_ns_min", r->rest_min_ns, ",");
            json_number("ns_per_pair", per_pair(r->frame_median_ns, r->pairs_active), ",");
            json_number("net_ns_per_pair",
                        per_pair(r->frame_median_ns - r->rest_median_ns, r->pairs_active), ",");
            json_number("max_move", r->max_move, ",");
            json_number("max_diff_vs_library", r->max_diff, ",");
            json_number("time_vs_library", vs_library(c, k), ",");
            json_number("checksum", r->checksum, "}");
        }
        printf("]}");
    }
    if (crowd) {
        printf(",");
        crowd_print_json_case(crowd, report);
    }
    printf("],");
    json_number("control_sum", sink + (crowd ? report->control : 0.0), "}\n");
}

/* ---- command line ------------------------------------------------------------------------- */

static void usage(FILE *f)
{
    fprintf(f,
            "usage: bench_evaluate [--runs N] [--warmup N] [--naive-runs N] [--crowd-faces N]\n"
            "                      [--facedata DIR] [--json] [--help]\n"
            "Times one frame of fm_muscles_evaluate and of its baselines (the scalar kernels, a\n"
            "1995-style loop, dense and sparse morph targets): the Waters face (from DIR/waters),\n"
            "the built-in face and a 50,000-vertex grid with 64 muscles, in both combine modes;\n"
            "then a crowd of speaking faces with normals (bench_crowd's case).\n"
            "  --runs N       timed frames per figure (default %u); the median and min are shown\n"
            "  --warmup N     untimed frames first (default %u)\n"
            "  --naive-runs N at most N timed frames of the 1995-style loop (default %u)\n"
            "  --crowd-faces N faces in the crowd case (default %u; 0 leaves it out)\n"
            "  --facedata DIR the reference data folder (default: %s)\n"
            "  --json         print the figures as one JSON object instead of a table\n"
            "  --help         print this and exit\n",
            (unsigned)DEFAULT_RUNS, (unsigned)DEFAULT_WARMUP, (unsigned)DEFAULT_NAIVE_RUNS,
            (unsigned)DEFAULT_CROWD_FACES,
#ifdef FM_FACEDATA_DIR
            FM_FACEDATA_DIR
#else
            "none"
#endif
    );
}

static int parse_count(const char *flag, const char *text, uint32_t min, uint32_t *out)
{
    char *end;
    errno = 0;
    unsigned long v = text ? strtoul(text, &end, 10) : 0;
    if (!text || errno || end == text || *end || text[0] == '-' || v < min || v > 10000000ul) {
        fprintf(stderr, "bench_evaluate: %s expects a whole number from %u to 10000000, got '%s'\n",
                flag, (unsigned)min, text ? text : "");
        return 0;
    }
    *out = (uint32_t)v;
    return 1;
}

/* Returns -1 to go on, else the exit status. */
static int parse_args(int argc, char **argv, options *opt)
{
    opt->runs = DEFAULT_RUNS;
    opt->warmup = DEFAULT_WARMUP;
    opt->naive_runs = DEFAULT_NAIVE_RUNS;
    opt->crowd_faces = DEFAULT_CROWD_FACES;
    opt->json = 0;
#ifdef FM_FACEDATA_DIR
    opt->facedata = FM_FACEDATA_DIR;
#else
    opt->facedata = NULL;
#endif
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(a, "--json") == 0) {
            opt->json = 1;
        } else if (strcmp(a, "--runs") == 0) {
            if (!parse_count(a, value, 1, &opt->runs))
                return 2;
            i++;
        } else if (strcmp(a, "--naive-runs") == 0) {
            if (!parse_count(a, value, 1, &opt->naive_runs))
                return 2;
            i++;
        } else if (strcmp(a, "--crowd-faces") == 0) {
            if (!parse_count(a, value, 0, &opt->crowd_faces))
                return 2;
            i++;
        } else if (strcmp(a, "--warmup") == 0) {
            if (!parse_count(a, value, 0, &opt->warmup))
                return 2;
            i++;
        } else if (strcmp(a, "--facedata") == 0) {
            if (!value) {
                fprintf(stderr, "bench_evaluate: --facedata expects a folder\n");
                return 2;
            }
            opt->facedata = value;
            i++;
        } else {
            fprintf(stderr, "bench_evaluate: unknown argument '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }
    return -1;
}

int main(int argc, char **argv)
{
    options opt;
    int status = parse_args(argc, argv, &opt);
    if (status >= 0)
        return status;

    struct timespec ts;
    if (clock_gettime(CLOCK_MONOTONIC, &ts) != 0) {
        fprintf(stderr, "bench_evaluate: clock_gettime(CLOCK_MONOTONIC): %s\n", strerror(errno));
        return 1;
    }
    double overhead = timer_overhead_ns();

    bench_case cases[3];
    if (bench_waters(&opt, &cases[0]) != 0 || bench_builtin(&opt, &cases[1]) != 0 ||
        bench_synthetic(&opt, &cases[2]) != 0)
        return 1;
    crowd_options crowd = {opt.crowd_faces, 60, opt.runs / 20 > 3 ? opt.runs / 20 : 3};
    crowd_report report;
    if (opt.crowd_faces > 0 && crowd_run(&crowd, &report) != 0)
        return 1;
    const crowd_options *with_crowd = opt.crowd_faces > 0 ? &crowd : NULL;
    if (opt.json) {
        print_json(cases, 3, &opt, overhead, with_crowd, &report);
        return 0;
    }
    print_table(cases, 3, &opt, overhead);
    if (with_crowd) {
        printf("\ncrowd: ");
        crowd_print_table(&crowd, &report);
        printf("  control sum of the crowd: %.6g\n", report.control);
    }
    return 0;
}
