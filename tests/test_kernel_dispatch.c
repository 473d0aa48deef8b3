/* Kernel choice (lib/muscle/kernel.c, kernel.h): the name fm_muscles_info reports, the forced
 * scalar path, and every fast kernel this CPU runs against the scalar reference on random
 * meshes, rigs and activations. The fast kernels do the reference's float operations in the
 * reference's order, compiled without contraction into fused multiply-adds. In additive mode
 * the tolerance is zero: frames must be equal bit for bit. In sequential mode the linear,
 * sphincter and Waters falloffs take their cosine from a polynomial within 2^-24 of cosf
 * (kernel_vector.c), so a falloff moves by at most 2^-23 and a displacement of magnitude D by
 * at most D 2^-23; later muscles carry that on, and a sum whose terms moved rounds to a
 * neighbouring float of the coordinates' magnitude M. The bound checked is therefore
 * 2^-21 (M + n D), n the rig's muscle count and D the largest distance a vertex moved from
 * rest in the reference's frame: a factor 4 over that estimate's leading terms, for the
 * compounding over muscles. In both modes bytes outside the positions stay untouched. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"
#include "kernel.h"
#include "muscle.h"

static const char *const fast_names[] = {"avx512", "avx2", "neon"};
static const uint32_t strides[] = {12, 16, 32};

/* ---- random numbers ------------------------------------------------------------------------ */

static uint32_t next(uint64_t *seed)
{
    *seed = *seed * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(*seed >> 33);
}

static float uniform(uint64_t *seed, float lo, float hi)
{
    return lo + (hi - lo) * (float)(next(seed) & 0xffffff) / (float)0x1000000;
}

/* ---- layers -------------------------------------------------------------------------------- */

/* A layer built with FM_KERNEL set to `request` (NULL: unset) at creation, or NULL if the
 * descriptors are rejected. */
static fm_muscles *layer_with(const fm_mesh *mesh, const fm_muscle_desc *ms, uint32_t n,
                              int32_t mode, const char *request)
{
    if (request)
        setenv("FM_KERNEL", request, 1);
    else
        unsetenv("FM_KERNEL");
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.mode = mode;
    d.muscles = ms;
    d.muscle_count = n;
    fm_muscles *layer = NULL;
    fm_result r = fm_muscles_create(mesh, &d, &layer, NULL);
    unsetenv("FM_KERNEL");
    return r == FM_OK ? layer : NULL;
}

static int is_documented(const char *kernel)
{
    return kernel && (strcmp(kernel, "avx512") == 0 || strcmp(kernel, "avx2") == 0 ||
                      strcmp(kernel, "neon") == 0 || strcmp(kernel, "scalar") == 0);
}

/* The kernel a layer should choose unforced: the first fast one this CPU runs, or scalar when
 * none does (or the build forced scalar, which the layer then reports). */
static const char *best_kernel(void)
{
    fm__kernels k;
    for (size_t i = 0; i < COUNT_OF(fast_names); i++)
        if (fm__kernels_find(fast_names[i], &k))
            return fast_names[i];
    return "scalar";
}

/* ---- random rigs --------------------------------------------------------------------------- */

/* Sphincters given turned gain axes so far (their matrix path), for the summary lines. */
static uint32_t turned_sphincters;

/* Random orthonormal rows (a rotation from a random unit quaternion), within float rounding. */
static void random_axes(uint64_t *seed, float rows[9])
{
    double q[4], n;
    do {
        n = 0.0;
        for (int i = 0; i < 4; i++) {
            q[i] = uniform(seed, -1.0f, 1.0f);
            n += q[i] * q[i];
        }
    } while (n < 0.01 || n > 1.0);
    double w = q[0] / sqrt(n), x = q[1] / sqrt(n), y = q[2] / sqrt(n), z = q[3] / sqrt(n);
    const double r[9] = {
        1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
        2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
        2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
    for (int i = 0; i < 9; i++)
        rows[i] = (float)r[i];
}

/* A random muscle of `kind` around the mesh's bounds lo..hi; group: a weight group's name or
 * NULL. */
static void random_muscle(uint64_t *seed, int32_t kind, const float lo[3], const float hi[3],
                          const char *group, char *name, size_t name_size, fm_muscle_desc *d)
{
    fm_muscle_desc_default(d, kind);
    snprintf(name, name_size, "m%08x", (unsigned)next(seed));
    d->name = name;
    float size = 0.0f;
    for (int i = 0; i < 3; i++)
        size = fmaxf(size, hi[i] - lo[i]);
    size = fmaxf(size, 1e-3f);
    for (int i = 0; i < 3; i++) {
        d->origin[i] = uniform(seed, lo[i], hi[i]);
        d->target[i] = d->origin[i] + uniform(seed, -0.3f, 0.3f) * size;
        d->gain[i] = uniform(seed, -0.8f, 0.8f);
        d->pivot[i] = uniform(seed, lo[i], hi[i]) + uniform(seed, -0.5f, 0.5f) * size;
        d->axis[i] = uniform(seed, -1.0f, 1.0f);
    }
    d->axis[0] += 0.1f; /* never zero */
    d->radius = uniform(seed, 0.1f, 0.6f) * size;
    d->fall_start = uniform(seed, 0.0f, 0.3f) * size;
    d->fall_end = d->fall_start + uniform(seed, 0.1f, 0.6f) * size;
    d->zone_degrees = uniform(seed, 10.0f, 80.0f);
    d->angle_per_unit = uniform(seed, -0.8f, 0.8f);
    d->min_activation = uniform(seed, -1.0f, 0.0f);
    d->max_activation = uniform(seed, 0.5f, 2.0f);
    if (next(seed) % 4 == 0) {
        d->flags |= FM_MUSCLE_HAS_BOX;
        for (int i = 0; i < 3; i++) {
            float a = uniform(seed, lo[i], hi[i]), b = uniform(seed, lo[i], hi[i]);
            d->box_min[i] = fminf(a, b) - 0.1f * size;
            d->box_max[i] = fmaxf(a, b) + 0.1f * size;
        }
    }
    if (next(seed) % 5 == 0)
        d->side = (int32_t)(next(seed) % 3), d->side_plane_x = 0.5f * (lo[0] + hi[0]);
    d->weight_group = group;
    /* Half the sphincters act along turned axes. Their own generator, seeded from this one
     * without advancing it, keeps every other random muscle as it was before axes existed. */
    uint64_t side_seed = *seed ^ 0x9e3779b97f4a7c15ull;
    if (kind == FM_MUSCLE_SPHINCTER && next(&side_seed) % 2 == 0) {
        random_axes(&side_seed, d->gain_axes);
        turned_sphincters++;
    }
}

/* ---- comparing ----------------------------------------------------------------------------- */

/* Fills buf with a pattern every frame must leave alone outside the positions. */
static void fill_pattern(unsigned char *buf, size_t size)
{
    for (size_t i = 0; i < size; i++)
        buf[i] = (unsigned char)(0xa5 ^ (i * 7));
}

/* Asserts a and b are equal byte for byte; else prints the worst coordinate difference. */
static void assert_same_frame(const unsigned char *a, const unsigned char *b, size_t size,
                              uint32_t stride, const char *what)
{
    if (memcmp(a, b, size) == 0)
        return;
    double worst = 0.0;
    size_t at = 0;
    for (size_t i = 0; i + 4 <= size; i += 4) {
        float x, y;
        memcpy(&x, a + i, 4);
        memcpy(&y, b + i, 4);
        double d = fabs((double)x - y);
        if (memcmp(a + i, b + i, 4) != 0 && !(d <= worst)) {
            worst = d;
            at = i;
        }
    }
    print_error("%s: frames differ (stride %u); worst at byte %zu (vertex %zu): %g\n", what,
                (unsigned)stride, at, at / stride, worst);
    fail();
}

/* The sequential-mode difference seen that is the largest part of its bound, and the largest. */
static double worst_sequential, worst_sequential_bound, largest_sequential;

/* Asserts that the positions of a and b differ by at most 2^-21 (M + n D) (see the top of the
 * file), rest being the reference's rest frame; every other byte must be equal. */
static void assert_close_frame(const unsigned char *a, const unsigned char *b,
                               const unsigned char *rest, size_t size, uint32_t stride,
                               uint32_t muscles, const char *what)
{
    double magnitude = 0.0, moved = 0.0;
    for (size_t v = 0; v + stride <= size; v += stride)
        for (size_t c = 0; c < 12; c += 4) {
            float x, r;
            memcpy(&x, a + v + c, 4);
            memcpy(&r, rest + v + c, 4);
            magnitude = fmax(magnitude, fabs((double)x));
            moved = fmax(moved, fabs((double)x - r));
        }
    double bound = ldexp(magnitude + muscles * moved, -21), worst = 0.0;
    size_t at = 0;
    for (size_t v = 0; v + stride <= size; v += stride) {
        if (memcmp(a + v + 12, b + v + 12, stride - 12) != 0) {
            print_error("%s: bytes past the position of vertex %zu changed\n", what, v / stride);
            fail();
        }
        for (size_t c = 0; c < 12; c += 4) {
            float x, y;
            memcpy(&x, a + v + c, 4);
            memcpy(&y, b + v + c, 4);
            double d = fabs((double)x - y);
            if (!(d <= worst) && memcmp(a + v + c, b + v + c, 4) != 0) {
                worst = d;
                at = v + c;
            }
        }
    }
    if (!(worst <= bound)) {
        print_error("%s: sequential frames differ (stride %u) by %g at vertex %zu, more than "
                    "2^-21 (%g + %u * %g) = %g\n",
                    what, (unsigned)stride, worst, at / stride, magnitude, (unsigned)muscles,
                    moved, bound);
        fail();
    }
    largest_sequential = fmax(largest_sequential, worst);
    if (worst_sequential_bound == 0.0 ||
        worst / bound > worst_sequential / worst_sequential_bound) {
        worst_sequential = worst;
        worst_sequential_bound = bound;
    }
}

/* Prints and resets the sequential differences seen. */
static void print_worst_sequential(void)
{
    printf("  sequential mode: largest difference %g; closest to its bound: %g, %.3g of %g\n",
           largest_sequential, worst_sequential,
           worst_sequential_bound > 0.0 ? worst_sequential / worst_sequential_bound : 0.0,
           worst_sequential_bound);
    worst_sequential = worst_sequential_bound = largest_sequential = 0.0;
}

/* Evaluates `layer` with `kernels` into buf, whole (ranges == 0) or as `ranges` random pieces. */
static void evaluate_with(fm_muscles *layer, const fm__kernels *kernels, const float *acts,
                          uint32_t n, uint32_t vc, const uint32_t *cuts, uint32_t ranges,
                          unsigned char *buf, size_t size, uint32_t stride)
{
    fm__kernels kept = layer->kernels;
    layer->kernels = *kernels;
    fill_pattern(buf, size);
    if (ranges == 0) {
        assert_int_equal(fm_muscles_evaluate(layer, acts, n, (float *)(void *)buf, stride), FM_OK);
    } else {
        for (uint32_t r = 0; r < ranges; r++) {
            uint32_t begin = r == 0 ? 0 : cuts[r - 1], end = r + 1 == ranges ? vc : cuts[r];
            assert_int_equal(fm_muscles_evaluate_range(layer, acts, n, begin, end,
                                                       (float *)(void *)buf, stride),
                             FM_OK);
        }
    }
    layer->kernels = kept;
}

/* Compares every fast kernel this CPU runs with the scalar reference on one mesh and rig, in
 * both modes, every stride, whole and in ranges, at a few random activation vectors. Returns
 * how many comparisons ran with a fast kernel. */
static uint32_t compare_kernels(uint64_t *seed, const fm_mesh *mesh, const fm_muscle_desc *ms,
                                uint32_t n)
{
    static const int32_t modes[] = {FM_COMBINE_ADDITIVE, FM_COMBINE_SEQUENTIAL};
    uint32_t vc = fm_test_mesh_info(mesh).vertex_count;
    uint32_t compared = 0;
    size_t size = (size_t)vc * 32 + 32;
    unsigned char *want = malloc(size), *got = malloc(size), *rest = malloc(size);
    float *acts = malloc((n ? n : 1) * sizeof *acts);
    float *zeros = calloc(n ? n : 1, sizeof *zeros);
    assert_non_null(want);
    assert_non_null(got);
    assert_non_null(rest);
    assert_non_null(zeros);
    assert_non_null(acts);
    for (size_t mo = 0; mo < COUNT_OF(modes); mo++) {
        fm_muscles *scalar = layer_with(mesh, ms, n, modes[mo], "scalar");
        fm_muscles *best = layer_with(mesh, ms, n, modes[mo], NULL);
        if (!scalar || !best) { /* a random rig the layer rejects: both must reject it */
            assert_true(!scalar && !best);
            continue;
        }
        fm_muscles_info si = fm_test_muscles_info(scalar), bi = fm_test_muscles_info(best);
        assert_string_equal(si.kernel, "scalar");
        assert_true(is_documented(bi.kernel));
        fm__kernels reference = scalar->kernels;
        for (int round = 0; round < 4; round++) {
            for (uint32_t i = 0; i < n; i++) {
                uint32_t pick = next(seed) % 6;
                acts[i] = pick == 0 ? 0.0f : pick == 1 ? 1.0f : uniform(seed, -1.5f, 2.5f);
            }
            uint32_t cuts[3], ranges = round == 0 ? 0 : 1 + next(seed) % 4;
            for (uint32_t r = 0; r + 1 < ranges; r++)
                cuts[r] = vc ? next(seed) % (vc + 1) : 0;
            for (uint32_t r = 1; r + 1 < ranges; r++) /* ascending */
                for (uint32_t q = r; q > 0 && cuts[q - 1] > cuts[q]; q--) {
                    uint32_t tmp = cuts[q];
                    cuts[q] = cuts[q - 1];
                    cuts[q - 1] = tmp;
                }
            for (size_t s = 0; s < COUNT_OF(strides); s++) {
                size_t bytes = (size_t)vc * strides[s];
                const int sequential = modes[mo] == FM_COMBINE_SEQUENTIAL;
                evaluate_with(scalar, &reference, acts, n, vc, cuts, ranges, want, bytes,
                              strides[s]);
                if (sequential)
                    evaluate_with(scalar, &reference, zeros, n, vc, cuts, 0, rest, bytes,
                                  strides[s]);
                /* The layer as chosen, then every fast kernel over its fast layout. */
                evaluate_with(best, &best->kernels, acts, n, vc, cuts, ranges, got, bytes,
                              strides[s]);
                if (sequential && best->kernels.fast_layout)
                    assert_close_frame(want, got, rest, bytes, strides[s], n, bi.kernel);
                else
                    assert_same_frame(want, got, bytes, strides[s], bi.kernel);
                for (size_t f = 0; f < COUNT_OF(fast_names) && best->kernels.fast_layout; f++) {
                    fm__kernels k;
                    if (!fm__kernels_find(fast_names[f], &k))
                        continue;
                    evaluate_with(best, &k, acts, n, vc, cuts, ranges, got, bytes, strides[s]);
                    if (sequential)
                        assert_close_frame(want, got, rest, bytes, strides[s], n,
                                           fast_names[f]);
                    else
                        assert_same_frame(want, got, bytes, strides[s], fast_names[f]);
                    compared++;
                }
            }
        }
        fm_muscles_destroy(scalar);
        fm_muscles_destroy(best);
    }
    free(want);
    free(got);
    free(rest);
    free(acts);
    free(zeros);
    return compared;
}

static void random_rig(uint64_t *seed, const fm_mesh *mesh, const char *const *groups,
                       uint32_t group_count, fm_muscle_desc *ms, char (*names)[16], uint32_t n)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    for (uint32_t i = 0; i < n; i++) {
        int32_t kind = (int32_t)(FM_MUSCLE_LINEAR + i % 5); /* every kind in each rig of 5+ */
        const char *group = group_count && next(seed) % 3 == 0 ? groups[next(seed) % group_count]
                                                               : NULL;
        random_muscle(seed, kind, info.bounds_min, info.bounds_max, group, names[i],
                      sizeof names[i], &ms[i]);
    }
}

/* ---- tests --------------------------------------------------------------------------------- */

static void layer_reports_a_documented_kernel_and_scalar_when_forced(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(4, 0.5f);
    fm_muscle_desc m;
    fm_muscle_desc_default(&m, FM_MUSCLE_LINEAR);
    m.name = "pull";
    m.target[0] = 0.5f;
    static const char *const requests[] = {NULL, "scalar", "bogus", ""};
    for (size_t r = 0; r < COUNT_OF(requests); r++) {
        fm_muscles *layer = layer_with(mesh, &m, 1, FM_COMBINE_ADDITIVE, requests[r]);
        assert_non_null(layer);
        const char *kernel = fm_test_muscles_info(layer).kernel;
        printf("  FM_KERNEL=%s: %s\n", requests[r] ? requests[r] : "(unset)", kernel);
        assert_true(is_documented(kernel));
        if (requests[r] && strcmp(requests[r], "scalar") == 0) {
            assert_string_equal(kernel, "scalar");
            assert_null(layer->rest); /* the reference needs no fast layout */
        } else if (strcmp(kernel, "scalar") != 0) {
            /* Not forced by the build: the best kernel the CPU runs. */
            assert_string_equal(kernel, best_kernel());
            assert_non_null(layer->rest);
        }
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void fast_kernels_match_scalar_on_random_grids(void **state)
{
    (void)state;
    uint64_t seed = 0x5eed0001u;
    uint32_t compared = 0;
    for (int trial = 0; trial < 12; trial++) {
        fm_mesh *mesh = fm_test_grid(3 + next(&seed) % 28, uniform(&seed, 0.05f, 1.0f));
        uint32_t n = 1 + next(&seed) % 12;
        fm_muscle_desc ms[12];
        char names[12][16];
        random_rig(&seed, mesh, NULL, 0, ms, names, n);
        compared += compare_kernels(&seed, mesh, ms, n);
        fm_mesh_destroy(mesh);
    }
    printf("  %u frames of fast kernels compared (additive bit for bit); %u sphincters on "
           "turned axes\n",
           (unsigned)compared, (unsigned)turned_sphincters);
    turned_sphincters = 0;
    print_worst_sequential();
}

static void fast_kernels_match_scalar_on_random_loose_points(void **state)
{
    (void)state;
    uint64_t seed = 0x5eed0002u;
    uint32_t compared = 0;
    for (int trial = 0; trial < 12; trial++) {
        uint32_t vc = 1 + next(&seed) % 500;
        float *xyz = malloc((size_t)vc * 3 * sizeof *xyz);
        assert_non_null(xyz);
        float scale = uniform(&seed, 0.1f, 20.0f);
        for (uint32_t i = 0; i < 3 * vc; i++)
            xyz[i] = uniform(&seed, -scale, scale);
        if (vc > 2)
            xyz[3] = -0.0f; /* a negative zero the rest copy must keep */
        fm_mesh *mesh = fm_test_points(xyz, vc);
        uint32_t n = 1 + next(&seed) % 12;
        fm_muscle_desc ms[12];
        char names[12][16];
        random_rig(&seed, mesh, NULL, 0, ms, names, n);
        compared += compare_kernels(&seed, mesh, ms, n);
        fm_mesh_destroy(mesh);
        free(xyz);
    }
    printf("  %u frames of fast kernels compared (additive bit for bit); %u sphincters on "
           "turned axes\n",
           (unsigned)compared, (unsigned)turned_sphincters);
    turned_sphincters = 0;
    print_worst_sequential();
}

static void fast_kernels_match_scalar_on_the_builtin_face_with_groups(void **state)
{
    (void)state;
    uint64_t seed = 0x5eed0003u;
    fm_mesh *mesh = fm_test_builtin_face(1);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const char *groups[64];
    uint32_t group_count = info.group_count < 64 ? info.group_count : 64;
    for (uint32_t g = 0; g < group_count; g++)
        groups[g] = fm_test_group_at(mesh, g).name;
    uint32_t compared = 0;
    for (int trial = 0; trial < 6; trial++) {
        uint32_t n = 5 + next(&seed) % 8;
        fm_muscle_desc ms[12];
        char names[12][16];
        random_rig(&seed, mesh, groups, group_count, ms, names, n);
        compared += compare_kernels(&seed, mesh, ms, n);
    }
    /* The default rig itself, in both modes. */
    for (int mode = 0; mode < 2; mode++) {
        fm_rig *rig = fm_test_default_rig(1, mode == 0 ? FM_COMBINE_ADDITIVE : FM_COMBINE_SEQUENTIAL);
        const fm_muscles *layer = fm_test_rig_info(rig).muscles;
        uint32_t n = fm_test_muscles_info(layer).muscle_count;
        fm_muscle_desc *ms = calloc(n, sizeof *ms);
        assert_non_null(ms);
        for (uint32_t i = 0; i < n; i++) {
            fm_muscle_desc_default(&ms[i], FM_MUSCLE_NONE);
            assert_int_equal(fm_muscles_get_muscle(layer, i, &ms[i], NULL), FM_OK);
        }
        compared += compare_kernels(&seed, fm_test_muscles_info(layer).mesh, ms, n);
        free(ms);
        fm_rig_destroy(rig);
    }
    fm_mesh_destroy(mesh);
    printf("  %u frames of fast kernels compared (additive bit for bit); %u sphincters on "
           "turned axes\n",
           (unsigned)compared, (unsigned)turned_sphincters);
    turned_sphincters = 0;
    print_worst_sequential();
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(layer_reports_a_documented_kernel_and_scalar_when_forced),
        cmocka_unit_test(fast_kernels_match_scalar_on_random_grids),
        cmocka_unit_test(fast_kernels_match_scalar_on_random_loose_points),
        cmocka_unit_test(fast_kernels_match_scalar_on_the_builtin_face_with_groups),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
