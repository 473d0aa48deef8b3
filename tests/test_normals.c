/* Normals (lib/mesh/mesh.c; fm_face_evaluate_normals and fm_face_update_normals in
 * lib/face/face.c): Newell normals by hand, the range form and the face's incremental forms
 * (from rest, and frame after frame) against the whole computation bit for bit, buffers and
 * bad arguments. */
#define FM_EXPERIMENTAL

#include <fenv.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "facemuscle/facemuscle.h"
#include "fm_test.h"

static fm_mesh *mesh_of(const float *xyz, uint32_t vertices, const uint32_t *sizes,
                        uint32_t polygons, const uint32_t *indices, uint32_t index_count)
{
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = vertices;
    d.positions = xyz;
    d.polygon_count = polygons;
    d.polygon_sizes = sizes;
    d.indices = indices;
    d.index_count = index_count;
    fm_mesh *mesh = NULL;
    fm_error err;
    if (fm_mesh_create(&d, &mesh, &err) != FM_OK)
        fail_msg("fm_mesh_create: %s", err.message);
    return mesh;
}

static void assert_vec3_near(const float *n, double x, double y, double z, double tol)
{
    assert_near(n[0], x, tol);
    assert_near(n[1], y, tol);
    assert_near(n[2], z, tol);
}

/* Normals of rest and posed positions agree to 1e-6: a unit vector's float rounding. */
static void a_unit_square_has_normal_plus_z_at_every_corner(void **state)
{
    (void)state;
    const float xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t sizes[1] = {4}, idx[4] = {0, 1, 2, 3};
    fm_mesh *mesh = mesh_of(xyz, 4, sizes, 1, idx, 4);
    float n[12];
    assert_int_equal(fm_mesh_compute_normals(mesh, xyz, 12, n, 12), FM_OK);
    for (int i = 0; i < 4; i++) {
        assert_float_exact(n[3 * i], 0.0f);
        assert_float_exact(n[3 * i + 1], 0.0f);
        assert_float_exact(n[3 * i + 2], 1.0f);
    }
    fm_mesh_destroy(mesh);
}

/* The triangle (1,0,0), (0,1,0), (0,0,1): normal (1,1,1)/sqrt(3) at each corner. */
static void a_tilted_triangle_has_the_normal_of_its_plane(void **state)
{
    (void)state;
    const float xyz[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const uint32_t idx[3] = {0, 1, 2};
    fm_mesh *mesh = mesh_of(xyz, 3, NULL, 1, idx, 3);
    float n[9];
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
    double s = 1.0 / sqrt(3.0);
    for (int i = 0; i < 3; i++)
        assert_vec3_near(n + 3 * i, s, s, s, 1e-6);
    fm_mesh_destroy(mesh);
}

/* A warped quad (0,0,0), (1,0,0), (1,1,1), (0,1,0): Newell's sum is the cross product of the
 * diagonals, (1,1,1) x (-1,1,0) = (-1,-1,2), so every corner gets (-1,-1,2)/sqrt(6) (by hand:
 * the edge terms (yi - yj)(zi + zj) add to -1, (zi - zj)(xi + xj) to -1, (xi - xj)(yi + yj)
 * to 2). */
static void a_warped_quad_has_newells_normal(void **state)
{
    (void)state;
    const float xyz[12] = {0, 0, 0, 1, 0, 0, 1, 1, 1, 0, 1, 0};
    const uint32_t sizes[1] = {4}, idx[4] = {0, 1, 2, 3};
    fm_mesh *mesh = mesh_of(xyz, 4, sizes, 1, idx, 4);
    float n[12];
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
    double s = 1.0 / sqrt(6.0);
    for (int i = 0; i < 4; i++)
        assert_vec3_near(n + 3 * i, -s, -s, 2 * s, 1e-6);
    fm_mesh_destroy(mesh);
}

/* A vertex no polygon uses, and the corners of a zero-area (collinear) triangle, get zeros. */
static void vertices_without_area_get_zero_normals(void **state)
{
    (void)state;
    const float xyz[15] = {0, 0, 0, 1, 0, 0, 2, 0, 0, 0, 0, 0, 5, 5, 5};
    const uint32_t idx[3] = {0, 1, 2};
    fm_mesh *mesh = mesh_of(xyz, 5, NULL, 1, idx, 3);
    float n[15];
    memset(n, 0x7f, sizeof n);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
    for (int k = 0; k < 15; k++)
        assert_float_exact(n[k], 0.0f);
    memset(n, 0x7f, sizeof n);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, xyz, 12, 3, 5, n, 12), FM_OK);
    for (int k = 9; k < 15; k++)
        assert_float_exact(n[k], 0.0f);
    assert_int_equal(fm_test_bits(n[0]), 0x7f7f7f7fu); /* outside the range: untouched */
    fm_mesh_destroy(mesh);
}

/* Zero-area vertices and the padding of the vector normalisation divide nothing by zero: a
 * program that traps invalid operations (as engines' debug builds do) must not stop here. */
static void normals_raise_no_invalid_operation(void **state)
{
    (void)state;
    const float xyz[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 7, 7, 7, -3, 2, 1};
    const uint32_t idx[3] = {0, 1, 2};
    feclearexcept(FE_ALL_EXCEPT);
    fm_mesh *mesh = mesh_of(xyz, 5, NULL, 1, idx, 3); /* rest normals are gathered here */
    float n[15];
    assert_int_equal(fm_mesh_compute_normals(mesh, xyz, 12, n, 12), FM_OK);
    for (uint32_t begin = 0; begin < 5; begin++)
        assert_int_equal(fm_mesh_compute_normals_range(mesh, xyz, 12, begin, 5, n, 12), FM_OK);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, NULL, 12, 0, 5, n, 12), FM_OK);
    assert_int_equal(fetestexcept(FE_INVALID | FE_DIVBYZERO), 0);
    assert_float_exact(n[2], 1.0f);
    assert_float_exact(n[9], 0.0f);
    fm_mesh_destroy(mesh);
}

/* ---- the built-in face ---------------------------------------------------------------------- */

static uint32_t rng_state = 12345u;
static uint32_t rng(void) { return fm_test_random_bits(&rng_state); }
static float rng_unit(void) { return (float)(rng() & 0xffff) / 65535.0f; }

/* Random positions near the rest pose, so that no normal is the rest one. */
static float *jittered(const fm_mesh *mesh, uint32_t n)
{
    float *p = fm_test_positions(mesh);
    for (uint32_t k = 0; k < 3 * n; k++)
        p[k] += 0.002f * (rng_unit() - 0.5f);
    return p;
}

static void assert_same_bits(const float *a, const float *b, uint32_t n, const char *what)
{
    for (uint32_t i = 0; i < 3 * n; i++)
        if (fm_test_bits(a[i]) != fm_test_bits(b[i]))
            fail_msg("%s: vertex %u component %u: %.9g (0x%08x) != %.9g (0x%08x)", what,
                     (unsigned)(i / 3), (unsigned)(i % 3), (double)a[i],
                     (unsigned)fm_test_bits(a[i]), (double)b[i], (unsigned)fm_test_bits(b[i]));
}

static void the_range_form_over_random_splits_equals_the_whole_bit_for_bit(void **state)
{
    (void)state;
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_mesh *mesh = fm_test_builtin_face(detail);
        uint32_t n = fm_test_mesh_info(mesh).vertex_count;
        float *pos = jittered(mesh, n);
        float *whole = malloc(12 * (size_t)n), *parts = malloc(12 * (size_t)n);
        assert_non_null(whole);
        assert_non_null(parts);
        assert_int_equal(fm_mesh_compute_normals(mesh, pos, 12, whole, 12), FM_OK);
        for (int trial = 0; trial < 20; trial++) {
            memset(parts, 0xff, 12 * (size_t)n);
            uint32_t begin = 0;
            while (begin < n) {
                uint32_t len = trial == 0 ? 1 : 1 + rng() % (trial < 10 ? 7u : 300u);
                uint32_t end = begin + len > n ? n : begin + len;
                assert_int_equal(
                    fm_mesh_compute_normals_range(mesh, pos, 12, begin, end, parts, 12), FM_OK);
                begin = end;
            }
            assert_same_bits(parts, whole, n, "range");
        }
        /* Rest pose: NULL positions, whole and ranges, equal the rest positions passed. */
        float *rest = fm_test_positions(mesh);
        assert_int_equal(fm_mesh_compute_normals(mesh, rest, 12, whole, 12), FM_OK);
        assert_int_equal(fm_mesh_compute_normals_range(mesh, NULL, 0, 0, n / 3, parts, 12), FM_OK);
        assert_int_equal(fm_mesh_compute_normals_range(mesh, NULL, 0, n / 3, n, parts, 12), FM_OK);
        assert_same_bits(parts, whole, n, "rest");
        /* An empty range writes nothing and succeeds. */
        assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, n, n, parts, 12), FM_OK);
        print_message("detail %u: %u vertices, 20 random splits equal the whole\n",
                      (unsigned)detail, (unsigned)n);
        free(rest);
        free(pos);
        free(whole);
        free(parts);
        fm_mesh_destroy(mesh);
    }
}

/* fm_face_evaluate_normals against fm_face_evaluate + fm_mesh_compute_normals, bit for bit. */
static void check_face(const fm_face *face, const fm_mesh *mesh, uint32_t n, const char *what)
{
    float *pos = malloc(12 * (size_t)n), *want = malloc(12 * (size_t)n);
    float *p2 = malloc(12 * (size_t)n), *got = malloc(12 * (size_t)n);
    assert_non_null(pos);
    assert_non_null(want);
    assert_non_null(p2);
    assert_non_null(got);
    assert_int_equal(fm_face_evaluate(face, pos, 12), FM_OK);
    assert_int_equal(fm_mesh_compute_normals(mesh, pos, 12, want, 12), FM_OK);
    memset(got, 0xff, 12 * (size_t)n);
    assert_int_equal(fm_face_evaluate_normals(face, p2, 12, got, 12), FM_OK);
    assert_memory_equal(p2, pos, 12 * (size_t)n);
    assert_same_bits(got, want, n, what);
    /* Interleaved: position at bytes 0..11, normal at 16..27, 32 bytes a vertex. */
    float *vb = malloc(32 * (size_t)n);
    assert_non_null(vb);
    memset(vb, 0xff, 32 * (size_t)n);
    assert_int_equal(fm_face_evaluate_normals(face, vb, 32, vb + 4, 32), FM_OK);
    for (uint32_t i = 0; i < n; i++) {
        assert_memory_equal(vb + 8 * i, pos + 3 * i, 12);
        assert_memory_equal(vb + 8 * i + 4, want + 3 * i, 12);
        assert_int_equal(fm_test_bits(vb[8 * i + 3]), 0xffffffffu);
        assert_int_equal(fm_test_bits(vb[8 * i + 7]), 0xffffffffu);
    }
    free(vb);
    free(pos);
    free(want);
    free(p2);
    free(got);
}

/* Runs check on a fixture with the default expressions at details 1 and 2, in either mode. */
static void at_details_1_and_2(void (*check)(fm_test_fixture *f))
{
    const int32_t modes[2] = {FM_COMBINE_ADDITIVE, FM_COMBINE_SEQUENTIAL};
    for (int mi = 0; mi < 2; mi++)
        for (uint32_t detail = 1; detail <= 2; detail++) {
            fm_test_fixture f;
            fm_test_fixture_open(&f, detail, modes[mi], FM_TEST_EXPRESSIONS);
            check(&f);
            fm_test_fixture_close(&f);
        }
}

static void the_incremental_form_equals_the_whole_bit_for_bit_at(fm_test_fixture *f)
{
    static const char *const expressions[] = {"neutral",  "smile", "happiness", "horror",
                                              "surprise", "kiss",  "anger",     "disgust"};
    fm_face *face = f->face;
    fm_face_info info = fm_test_face_info(face);
    fm_error err;
    uint32_t n = info.vertex_count;
    check_face(face, info.mesh, n, "rest");
    for (size_t e = 0; e < COUNT_OF(expressions); e++) {
        fm_face_reset(face);
        if (fm_face_set_expression(face, expressions[e], 1.0f, &err) != FM_OK)
            fail_msg("%s", err.message);
        check_face(face, info.mesh, n, expressions[e]);
    }
    /* Random activations: a few muscles at a time, then all of them. */
    float *values = malloc(sizeof(float) * info.muscle_count);
    assert_non_null(values);
    const fm_muscles *layer = f->layer;
    for (int trial = 0; trial < 12; trial++) {
        /* The first four trials move one muscle only: the rest normals plus that
         * muscle's list, not the whole computation. */
        uint32_t only = rng() % info.muscle_count;
        for (uint32_t i = 0; i < info.muscle_count; i++) {
            fm_muscle_desc md;
            fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
            assert_int_equal(fm_muscles_get_muscle(layer, i, &md, NULL), FM_OK);
            int on = trial < 4 ? i == only : trial == 11 || rng() % 8 == 0;
            float lo = md.min_activation, hi = md.max_activation;
            values[i] = on ? lo + (hi - lo) * rng_unit() : 0.0f;
            if (values[i] < lo || values[i] > hi)
                values[i] = 0.0f;
            if (on && trial < 4 && values[i] == 0.0f)
                values[i] = hi != 0.0f ? hi : lo;
        }
        fm_face_reset(face);
        if (fm_face_set_muscles(face, values, info.muscle_count, &err) != FM_OK)
            fail_msg("%s", err.message);
        check_face(face, info.mesh, n, "random activations");
    }
    print_message("mode %d detail %u: %u expressions and 12 random activations equal "
                  "the whole computation\n",
                  (int)f->mode, (unsigned)f->detail, (unsigned)COUNT_OF(expressions));
    free(values);
}

static void the_incremental_form_equals_the_whole_bit_for_bit(void **state)
{
    (void)state;
    at_details_1_and_2(the_incremental_form_equals_the_whole_bit_for_bit_at);
}

/* One frame of fm_face_update_normals into the interleaved buffer vb (position at bytes 0..11,
 * normal at 16..27) from the activations `previous`, against fm_face_evaluate_normals into a
 * fresh buffer, bit for bit; then previous becomes the face's activations. */
static void check_update(const fm_face *face, uint32_t n, float *previous, float *vb,
                         const char *what)
{
    fm_face_info info = fm_test_face_info(face);
    float *pos = malloc(12 * (size_t)n), *want = malloc(12 * (size_t)n);
    assert_non_null(pos);
    assert_non_null(want);
    assert_int_equal(fm_face_evaluate_normals(face, pos, 12, want, 12), FM_OK);
    assert_int_equal(
        fm_face_update_normals(face, previous, info.muscle_count, vb, 32, vb + 4, 32), FM_OK);
    for (uint32_t i = 0; i < n; i++) {
        if (memcmp(vb + 8 * i, pos + 3 * i, 12) != 0 ||
            memcmp(vb + 8 * i + 4, want + 3 * i, 12) != 0)
            fail_msg("%s: vertex %u differs from fm_face_evaluate_normals", what, (unsigned)i);
    }
    assert_int_equal(fm_face_get_activations(face, previous, info.muscle_count), FM_OK);
    free(pos);
    free(want);
}

static void frame_after_frame_updates_equal_the_whole_bit_for_bit_at(fm_test_fixture *f)
{
    fm_face *face = f->face;
    fm_face_info info = fm_test_face_info(face);
    fm_error err;
    uint32_t n = info.vertex_count, m = info.muscle_count;
    float *vb = malloc(32 * (size_t)n), *previous = calloc(m, sizeof(float));
    float *values = calloc(m, sizeof(float));
    assert_non_null(vb);
    assert_non_null(previous);
    assert_non_null(values);
    /* The buffer starts at rest, previous at zeros. */
    assert_int_equal(fm_face_evaluate_normals(face, vb, 32, vb + 4, 32), FM_OK);
    const fm_muscles *layer = f->layer;
    uint32_t small = 0;
    for (int step = 0; step < 48; step++) {
        /* Change no muscle, one, two, or a quarter of them; then and again at step 24
         * the buffer's normals come from the separate functions instead. */
        uint32_t changes = step % 4 == 0 ? 0 : step % 4 == 3 ? m / 4 : (uint32_t)step % 4;
        small += changes == 1;
        for (uint32_t c = 0; c < changes; c++) {
            uint32_t i = rng() % m;
            fm_muscle_desc md;
            fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
            assert_int_equal(fm_muscles_get_muscle(layer, i, &md, NULL), FM_OK);
            float lo = md.min_activation > 0.0f ? md.min_activation : 0.0f;
            float hi = md.max_activation;
            values[i] = rng() % 5 == 0 ? 0.0f : lo + (hi - lo) * rng_unit();
        }
        if (fm_face_set_muscles(face, values, m, &err) != FM_OK)
            fail_msg("%s", err.message);
        if (step == 24 || step == 25)
            assert_int_equal(fm_face_set_expression(face, "smile", 0.5f, &err), FM_OK);
        check_update(face, n, previous, vb, "a frame after a frame");
        if (step == 24) {
            assert_int_equal(fm_face_evaluate(face, vb, 32), FM_OK);
            assert_int_equal(fm_mesh_compute_normals(info.mesh, vb, 32, vb + 4, 32), FM_OK);
        }
    }
    /* Nothing changed since previous: no normal is computed, so planted bits stay. */
    for (uint32_t i = 0; i < n; i++)
        memset(vb + 8 * i + 4, 0xee, 12);
    assert_int_equal(fm_face_update_normals(face, previous, m, vb, 32, vb + 4, 32), FM_OK);
    for (uint32_t i = 0; i < n; i++)
        assert_int_equal(fm_test_bits(vb[8 * i + 4]), 0xeeeeeeeeu);
    print_message("mode %d detail %u: 48 frames (%u moving one muscle) updated in place "
                  "equal the whole computation\n",
                  (int)f->mode, (unsigned)f->detail, (unsigned)small);
    free(values);
    free(previous);
    free(vb);
}

static void frame_after_frame_updates_equal_the_whole_bit_for_bit(void **state)
{
    (void)state;
    at_details_1_and_2(frame_after_frame_updates_equal_the_whole_bit_for_bit_at);
}

static void a_speaking_face_equals_the_whole_bit_for_bit(void **state)
{
    (void)state;
    fm_face *face = NULL;
    fm_error err;
    if (fm_face_create(NULL, &face, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_face_info info = fm_test_face_info(face);
    fm_track *track = NULL;
    if (fm_track_create(info.phonemes, NULL, &track, &err) != FM_OK)
        fail_msg("%s", err.message);
    static const char *const phonemes[] = {"AA", "M", "OW", "F", "IY"};
    for (size_t k = 0; k < COUNT_OF(phonemes); k++) {
        uint32_t ph;
        assert_int_equal(fm_phoneme_find(phonemes[k], &ph, NULL, NULL), FM_OK);
        assert_int_equal(
            fm_track_add_phoneme(track, 0.2 * (double)k, 0.2 * (double)(k + 1), ph, 1.0f, NULL),
            FM_OK);
    }
    /* Frame after frame, once from scratch and once updating one buffer in place. */
    float *vb = malloc(32 * (size_t)info.vertex_count);
    float *previous = calloc(info.muscle_count, sizeof(float));
    assert_non_null(vb);
    assert_non_null(previous);
    assert_int_equal(fm_face_evaluate_normals(face, vb, 32, vb + 4, 32), FM_OK);
    for (double t = 0.0; t < 1.0; t += 0.07) {
        if (fm_face_set_track(face, track, t, &err) != FM_OK)
            fail_msg("%s", err.message);
        check_face(face, info.mesh, info.vertex_count, "speaking");
        check_update(face, info.vertex_count, previous, vb, "speaking, updated");
    }
    free(previous);
    free(vb);
    fm_track_destroy(track);
    fm_face_destroy(face);
}

/* ---- bad arguments -------------------------------------------------------------------------- */

static void bad_arguments_are_refused_writing_nothing(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_builtin_face(1);
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *pos = fm_test_positions(mesh);
    size_t size = 32 * (size_t)n + 64;
    unsigned char *buf = malloc(size);
    assert_non_null(buf);
    memset(buf, 0xa5, size);
    float *out = (float *)(void *)buf;
    float *odd = (float *)(void *)(buf + 2);
    assert_int_equal(fm_mesh_compute_normals_range(NULL, pos, 12, 0, n, out, 12),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, 0, n, NULL, 12),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 8, 0, n, out, 12),
                     FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, 0, n, out, 14),
                     FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, 0, n, odd, 12),
                     FM_ERR_MISALIGNED);
    assert_int_equal(fm_mesh_compute_normals(mesh, pos, 12, odd, 12), FM_ERR_MISALIGNED);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, 5, 4, out, 12),
                     FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, 0, n + 1, out, 12),
                     FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_mesh_compute_normals_range(mesh, pos, 12, n + 1, n + 1, out, 12),
                     FM_ERR_INDEX_RANGE);
    fm_mesh_destroy(mesh);

    fm_face *face = NULL;
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.detail = 1;
    assert_int_equal(fm_face_create(&fd, &face, NULL), FM_OK);
    float *nrm = (float *)(void *)(buf + 16 * (size_t)n);
    assert_int_equal(fm_face_evaluate_normals(NULL, out, 12, nrm, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_evaluate_normals(face, NULL, 12, nrm, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_evaluate_normals(face, out, 12, NULL, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_evaluate_normals(face, out, 11, nrm, 12), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_face_evaluate_normals(face, out, 12, nrm, 13), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_face_evaluate_normals(face, odd, 12, nrm, 12), FM_ERR_MISALIGNED);
    assert_int_equal(fm_face_evaluate_normals(face, out, 12, (float *)(void *)(buf + 18), 12),
                     FM_ERR_MISALIGNED);
    float previous[64] = {0};
    uint32_t m = fm_test_face_info(face).muscle_count;
    assert_true(m <= COUNT_OF(previous));
    assert_int_equal(fm_face_update_normals(NULL, previous, m, out, 12, nrm, 12),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_update_normals(face, NULL, m, out, 12, nrm, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_update_normals(face, previous, m - 1, out, 12, nrm, 12),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_update_normals(face, previous, m, NULL, 12, nrm, 12),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_update_normals(face, previous, m, out, 12, NULL, 12),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_update_normals(face, previous, m, out, 8, nrm, 12),
                     FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_face_update_normals(face, previous, m, out, 12, odd, 12),
                     FM_ERR_MISALIGNED);
    for (size_t k = 0; k < size; k++)
        if (buf[k] != 0xa5)
            fail_msg("byte %zu was written (0x%02x)", k, buf[k]);
    fm_face_destroy(face);
    free(buf);
    free(pos);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(a_unit_square_has_normal_plus_z_at_every_corner),
        cmocka_unit_test(a_tilted_triangle_has_the_normal_of_its_plane),
        cmocka_unit_test(a_warped_quad_has_newells_normal),
        cmocka_unit_test(vertices_without_area_get_zero_normals),
        cmocka_unit_test(normals_raise_no_invalid_operation),
        cmocka_unit_test(the_range_form_over_random_splits_equals_the_whole_bit_for_bit),
        cmocka_unit_test(the_incremental_form_equals_the_whole_bit_for_bit),
        cmocka_unit_test(frame_after_frame_updates_equal_the_whole_bit_for_bit),
        cmocka_unit_test(a_speaking_face_equals_the_whole_bit_for_bit),
        cmocka_unit_test(bad_arguments_are_refused_writing_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
