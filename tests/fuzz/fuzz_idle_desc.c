/* libFuzzer target for fm_idle_create and fm_idle_evaluate over a small fixed rig (one linear
 * muscle on a 3 x 3 grid, driven by the units the generator knows: AU45, AU61 to AU64, AU1,
 * AU2, AU26): the input decodes into an idle descriptor (seed, flags, every rate, range and
 * amplitude, sometimes from the edges of the float range, and the duration) and a few times
 * (fuzz_reader.h). The generator must either be built or fail with a message naming
 * fm_idle_create and no generator, also when an allocation fails (fuzz_alloc.h); a built one
 * must give every unit a value in [0, 1] at every finite time, the same at a time and that
 * time plus the duration, and blinks that fit the descriptor. Build with -DFM_BUILD_FUZZERS=ON
 * using clang, then run build/tests/fuzz_idle_desc [corpus folder]. */
#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"
#include "fuzz_reader.h"

#define VERTICES 9
#define UNITS 8
#define TIMES 4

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
    fm_muscle_desc m;
    fm_muscle_desc_default(&m, FM_MUSCLE_LINEAR);
    m.name = "pull";
    m.target[1] = 1.0f;
    m.radius = 2.5f;
    m.max_activation = 8.0f; /* every unit may drive it at once */
    fm_muscles_desc md;
    fm_muscles_desc_default(&md);
    md.muscles = &m, md.muscle_count = 1;
    static const char *const names[UNITS] = {"AU45", "AU61", "AU62", "AU63",
                                             "AU64", "AU1",  "AU2",  "AU26"};
    static const char *const pull[] = {"pull"};
    static const float one[] = {1.0f};
    fm_action_unit_desc u[UNITS];
    for (int k = 0; k < UNITS; k++) {
        fm_action_unit_desc_default(&u[k]);
        u[k].name = names[k], u[k].channel_count = 1, u[k].muscles = pull, u[k].weights = one;
    }
    fm_rig_desc rd;
    fm_rig_desc_default(&rd);
    rd.action_units = u, rd.action_unit_count = UNITS;
    if (fm_mesh_create(&d, &mesh, NULL) != FM_OK ||
        fm_muscles_create(mesh, &md, &layer, NULL) != FM_OK)
        abort();
    rd.muscles = layer;
    if (fm_rig_create(&rd, &rig, NULL) != FM_OK)
        abort();
}

typedef struct decoded {
    fm_idle_desc desc;
    double times[TIMES];
} decoded;

/* A small positive number of seconds most of the time, any float sometimes. */
static float read_seconds(reader *r)
{
    uint8_t b = read_byte(r);
    return b < 200 ? (float)b / 20.0f : read_float(r);
}

static void decode(const uint8_t *data, size_t size, decoded *d)
{
    memset(d, 0, sizeof *d);
    reader r = {data, size};
    fm_idle_desc_default(&d->desc);
    uint8_t head = read_byte(&r);
    d->desc.seed = read_u32(&r);
    d->desc.flags = read_count(&r, 20); /* 16 and above are not flags */
    if (head & 1)
        d->desc.reserved = read_byte(&r);
    if (head & 2) {
        d->desc.blink_interval_min = read_seconds(&r);
        d->desc.blink_interval_max = read_seconds(&r);
        d->desc.blink_duration_min = read_seconds(&r) / 10.0f;
        d->desc.blink_duration_max = read_seconds(&r) / 10.0f;
    }
    if (head & 4)
        d->desc.half_blink_share = read_float(&r);
    if (head & 8) {
        d->desc.gaze_range = read_float(&r);
        d->desc.brow_amplitude = read_float(&r);
        d->desc.breath_amplitude = read_float(&r);
    }
    if (head & 16)
        d->desc.breath_period = read_seconds(&r);
    if (head & 32) { /* a short span mostly, so that creation stays quick */
        uint8_t b = read_byte(&r);
        d->desc.duration = b < 250 ? 1.0 + b : (double)read_float(&r);
    }
    for (int k = 0; k < TIMES; k++) {
        uint8_t b = read_byte(&r);
        d->times[k] = b < 200 ? b * 3.7 - 100.0 : (double)read_float(&r);
    }
}

static int same(const float *a, const float *b)
{
    for (int k = 0; k < UNITS; k++)
        if (fabsf(a[k] - b[k]) > 1e-3f) /* a wrap's rounding of the time, at most */
            return 0;
    return 1;
}

/* A generator that was built: blinks that fit the descriptor and values in [0, 1]. */
static void check_idle(const decoded *d, const fm_idle *idle)
{
    fm_idle_info info = {.struct_size = sizeof info};
    if (fm_idle_get_info(idle, &info) != FM_OK || info.rig != rig || !(info.duration > 0.0))
        abort();
    for (uint32_t i = 0; i < info.blink_count && i < 64; i++) {
        fm_idle_blink b;
        if (fm_idle_get_blink(idle, i, &b) != FM_OK || !(b.start >= 0.0) ||
            !(b.start < info.duration) || !(b.duration > 0.0) || !(b.depth > 0.0f) ||
            !(b.depth <= 1.0f))
            abort();
    }
    fm_idle_blink none;
    if (fm_idle_get_blink(idle, info.blink_count, &none) != FM_ERR_INDEX_RANGE)
        abort();
    for (int k = 0; k < TIMES; k++) {
        float v[UNITS], w[UNITS];
        for (int u = 0; u < UNITS; u++)
            v[u] = -1.0f;
        fm_result r = fm_idle_evaluate(idle, d->times[k], v, UNITS);
        if (!isfinite(d->times[k])) {
            if (r != FM_ERR_NOT_FINITE || v[0] != -1.0f) /* nothing written */
                abort();
            continue;
        }
        if (r != FM_OK)
            abort();
        for (int u = 0; u < UNITS; u++)
            if (!(v[u] >= 0.0f && v[u] <= 1.0f))
                abort();
        /* The motion repeats after the duration (times of ordinary size only: past 1e9 s a
         * double no longer holds the fraction of a second that tells the two apart). */
        if (fabs(d->times[k]) < 1e6 &&
            (fm_idle_evaluate(idle, d->times[k] + info.duration, w, UNITS) != FM_OK || !same(v, w)))
            abort();
    }
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    decoded *d = user;
    d->desc.allocator = a;
    fm_idle *idle = NULL;
    fm_error err;
    fm_result r = fm_idle_create(rig, &d->desc, &idle, &err);
    if (r != FM_OK) {
        if (idle || err.code != r || strncmp(err.message, "fm_idle_create", 14) != 0 ||
            !fuzz_printable(err.message))
            abort();
        return r;
    }
    if (first)
        check_idle(d, idle);
    fm_idle_destroy(idle);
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
