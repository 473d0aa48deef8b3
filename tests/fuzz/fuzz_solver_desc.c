/* libFuzzer target for fm_solver_create and fm_solver_solve over a small fixed rig (a 3 x 3
 * grid with a linear muscle, a shape, a rotation and three action units over them): the input
 * decodes into a solver descriptor (space, flags, target vertices, weights, bounds, factors,
 * iterations, tolerance) and a set of targets near the rest pose (fuzz_reader.h). The solver
 * must either be built or fail with a message naming fm_solver_create and no solver, also when
 * an allocation fails (fuzz_alloc.h); a solve must give finite values within the bounds and a
 * consistent report, or FM_ERR_NOT_FINITE for a target or start that is not finite. Build with
 * -DFM_BUILD_FUZZERS=ON using clang, then run build/tests/fuzz_solver_desc [corpus folder]. */
#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"
#include "fuzz_reader.h"

#define VERTICES 9
#define MAX_TARGETS 12 /* past the mesh's 9, so that repeats and bad ids occur */
#define MAX_UNKNOWNS 52

static fm_mesh *mesh; /* made once, with its layer and rig */
static fm_muscles *layer;
static fm_rig *rig;

static void make_rig(void)
{
    static float xyz[VERTICES * 3];
    static const uint32_t quads[] = {0, 1, 4, 3, 1, 2, 5, 4, 3, 4, 7, 6, 4, 5, 8, 7};
    static const uint32_t sizes[] = {4, 4, 4, 4};
    for (int v = 0; v < VERTICES; v++)
        xyz[3 * v] = (float)(v % 3), xyz[3 * v + 1] = (float)(v / 3), xyz[3 * v + 2] = 0.0f;
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = VERTICES, d.positions = xyz;
    d.polygon_count = 4, d.polygon_sizes = sizes, d.indices = quads, d.index_count = 16;
    fm_muscle_desc m[3];
    fm_muscle_desc_default(&m[0], FM_MUSCLE_LINEAR);
    m[0].name = "pull";
    m[0].target[0] = 2.0f, m[0].target[1] = 2.0f;
    m[0].radius = 2.5f;
    static const uint32_t shape_vertices[] = {4, 5};
    static const float shape_offsets[] = {0.0f, 0.0f, 0.5f, 0.1f, 0.0f, 0.3f};
    fm_muscle_desc_default(&m[1], FM_MUSCLE_SHAPE);
    m[1].name = "bulge";
    m[1].shape_count = 2, m[1].shape_vertices = shape_vertices, m[1].shape_offsets = shape_offsets;
    m[1].min_activation = -1.0f;
    fm_muscle_desc_default(&m[2], FM_MUSCLE_ROTATION);
    m[2].name = "hinge";
    m[2].origin[0] = 1.0f, m[2].origin[1] = 0.0f;
    m[2].radius = 3.0f;
    m[2].pivot[1] = 2.0f;
    m[2].axis[0] = 1.0f;
    m[2].angle_per_unit = 0.6f;
    fm_muscles_desc md;
    fm_muscles_desc_default(&md);
    md.muscles = m, md.muscle_count = 3;
    static const char *const both[] = {"pull", "bulge"}, *const one[] = {"hinge"};
    static const char *const pull[] = {"pull"};
    static const float w2[] = {1.0f, 0.5f}, w1[] = {1.0f};
    fm_action_unit_desc u[3];
    for (int k = 0; k < 3; k++)
        fm_action_unit_desc_default(&u[k]);
    u[0].name = "AU12", u[0].channel_count = 2, u[0].muscles = both, u[0].weights = w2;
    u[1].name = "AU27", u[1].channel_count = 1, u[1].muscles = one, u[1].weights = w1;
    u[2].name = "AU12L", u[2].channel_count = 1, u[2].muscles = pull, u[2].weights = w1;
    fm_rig_desc rd;
    fm_rig_desc_default(&rd);
    rd.action_units = u, rd.action_unit_count = 3;
    if (fm_mesh_create(&d, &mesh, NULL) != FM_OK ||
        fm_muscles_create(mesh, &md, &layer, NULL) != FM_OK)
        abort();
    rd.muscles = layer;
    if (fm_rig_create(&rd, &rig, NULL) != FM_OK)
        abort();
}

typedef struct decoded {
    fm_solver_desc desc;
    uint32_t vertices[MAX_TARGETS];
    float weights[MAX_TARGETS];
    float lower[MAX_UNKNOWNS], upper[MAX_UNKNOWNS];
    float targets[MAX_TARGETS * 3];
    float initial[MAX_UNKNOWNS];
    int give_initial;
} decoded;

static void decode(const uint8_t *data, size_t size, decoded *d)
{
    memset(d, 0, sizeof *d);
    reader r = {data, size};
    fm_solver_desc_default(&d->desc);
    uint8_t head = read_byte(&r);
    d->desc.space = (int32_t)read_count(&r, 4); /* 3 is not a space */
    d->desc.flags = read_count(&r, 3);          /* 2 is not a flag */
    d->desc.vertex_count = read_count(&r, MAX_TARGETS + 1);
    for (uint32_t j = 0; j < d->desc.vertex_count; j++)
        d->vertices[j] = read_count(&r, VERTICES + 2);
    d->desc.vertices = (head & 1) ? NULL : d->vertices;
    uint32_t targets = d->desc.vertex_count ? d->desc.vertex_count : VERTICES;
    if (head & 2) {
        for (uint32_t j = 0; j < targets; j++)
            d->weights[j] = read_float(&r);
        d->desc.weights = d->weights;
    }
    if (head & 4) {
        for (uint32_t c = 0; c < MAX_UNKNOWNS; c++)
            d->lower[c] = read_float(&r), d->upper[c] = read_float(&r);
        d->desc.lower = d->lower;
        d->desc.upper = (head & 8) ? NULL : d->upper;
    }
    if (head & 16)
        d->desc.regularization = read_float(&r), d->desc.sparsity = read_float(&r);
    if (head & 32) {
        uint8_t b = read_byte(&r);
        d->desc.max_iterations = b < 250 ? b % 40 : read_u32(&r);
        d->desc.tolerance = read_float(&r);
    }
    /* Targets: the grid moved by small steps (sometimes by the edges of the float range). */
    for (uint32_t j = 0; j < targets; j++) {
        uint32_t v = d->desc.vertex_count ? d->vertices[j] % VERTICES : j;
        float rest[3] = {(float)(v % 3), (float)(v / 3), 0.0f};
        for (int a = 0; a < 3; a++)
            d->targets[3 * j + a] = rest[a] + read_float(&r) / 8.0f;
    }
    d->give_initial = (head & 64) != 0;
    for (uint32_t c = 0; d->give_initial && c < MAX_UNKNOWNS; c++)
        d->initial[c] = read_float(&r);
}

static int all_finite(const float *v, uint32_t n)
{
    for (uint32_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return 0;
    return 1;
}

/* One solve on a solver that was built: finite values within the bounds and a sane report. */
static void check_solve(const decoded *d, fm_solver *solver)
{
    fm_solver_info info = {.struct_size = sizeof info};
    if (fm_solver_get_info(solver, &info) != FM_OK || info.unknown_count > MAX_UNKNOWNS ||
        info.space != d->desc.space)
        abort();
    uint32_t n = info.unknown_count, t = info.vertex_count;
    float out[MAX_UNKNOWNS];
    for (uint32_t c = 0; c < n; c++)
        out[c] = -12345.0f;
    fm_solve_report rep = {.struct_size = sizeof rep};
    const float *initial = d->give_initial ? d->initial : NULL;
    fm_result r = fm_solver_solve(solver, d->targets, 12, initial, out, n, &rep);
    int finite_in = all_finite(d->targets, 3 * t) && (!initial || all_finite(initial, n));
    if (!finite_in) {
        if (r != FM_ERR_NOT_FINITE)
            abort();
        for (uint32_t c = 0; c < n; c++)
            if (out[c] != -12345.0f) /* nothing written on a failure */
                abort();
        return;
    }
    if (r != FM_OK || !all_finite(out, n) || rep.iterations > 1000 ||
        !(rep.rms_error >= 0.0f) || !(rep.max_error >= 0.0f) || !(rep.rest_rms_error >= 0.0f))
        abort();
    for (uint32_t c = 0; c < n; c++) {
        float lo = d->desc.lower ? d->lower[c] : -INFINITY;
        float hi = d->desc.upper ? d->upper[c] : INFINITY;
        if (out[c] < lo || out[c] > hi)
            abort();
    }
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    decoded *d = user;
    d->desc.allocator = a;
    fm_solver *solver = NULL;
    fm_error err;
    fm_result r = fm_solver_create(rig, &d->desc, &solver, &err);
    if (r != FM_OK) {
        if (solver || err.code != r || strncmp(err.message, "fm_solver_create", 16) != 0 ||
            !fuzz_printable(err.message))
            abort();
        return r;
    }
    if (first)
        check_solve(d, solver);
    fm_solver_destroy(solver);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!rig)
        make_rig();
    static decoded d;
    decode(data, size, &d);
    fuzz_twice(data, size, run, &d);
    return 0;
}
