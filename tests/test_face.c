/* Faces (lib/face/face.c): the ready face (built without a rig: it smiles, speaks and frees
 * everything it built), independent state over one shared rig, range and strided evaluation,
 * evaluation from several threads, the sequential default rig, descriptors and info structs of
 * other sizes, creation failures, and a face over a caller's rig resolving action units by
 * channel weight. */
#include <math.h>
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* ---- helpers ------------------------------------------------------------------------------ */

/* A face over the rig and expression set (rig NULL: a ready face), with the allocator (NULL:
 * malloc). */
static fm_result create_face(const fm_rig *rig, const fm_expressions *set,
                             const fm_allocator *allocator, fm_face **out, fm_error *err)
{
    fm_face_desc d;
    fm_face_desc_default(&d);
    d.rig = rig;
    d.expressions = set;
    d.allocator = allocator;
    return fm_face_create(&d, out, err);
}

static fm_face *new_face(const fm_test_fixture *f)
{
    fm_face *face = fm_test_face(f->rig, f->set, NULL);
    assert_ptr_equal(fm_test_face_info(face).rig, f->rig);
    return face;
}

/* Eight distinct poses, each with a rotation (jaw or lid) or several muscles in play. */
static void pose_number(fm_face *face, int k)
{
    static const char *const expressions[8] = {"smile", "frown",   "horror", "surprise",
                                               "kiss",  "sadness", "fear",   "smirk"};
    assert_int_equal(fm_face_set_expression(face, expressions[k], 0.4f + 0.075f * (float)k, NULL),
                     FM_OK);
    if (k % 2)
        assert_int_equal(fm_face_set_action_unit(face, "AU45L", 0.5f, NULL), FM_OK);
    if (k % 3 == 0)
        assert_int_equal(fm_face_set_muscle(face, "jaw", 0.25f, NULL), FM_OK);
}

static float *evaluate(const fm_face *face, uint32_t n)
{
    float *p = malloc(sizeof(float) * 3 * n);
    assert_non_null(p);
    assert_int_equal(fm_face_evaluate(face, p, 12), FM_OK);
    return p;
}

/* ---- state ---------------------------------------------------------------------------------- */

static void faces_over_one_rig_hold_independent_state(void **state)
{
    (void)state;
    enum { FACES = 8 };
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face *faces[FACES];
    for (int k = 0; k < FACES; k++)
        faces[k] = new_face(&f);
    for (int k = 0; k < FACES; k++)
        pose_number(faces[k], k);
    /* Each face is what a face posed alone the same way is, bit for bit. */
    float *got[FACES];
    for (int k = 0; k < FACES; k++) {
        got[k] = evaluate(faces[k], f.n);
        fm_face *alone = new_face(&f);
        pose_number(alone, k);
        float *want = evaluate(alone, f.n);
        assert_memory_equal(got[k], want, sizeof(float) * 3 * f.n);
        assert_memory_not_equal(got[k], f.rest, sizeof(float) * 3 * f.n);
        free(want);
        fm_face_destroy(alone);
    }
    for (int k = 1; k < FACES; k++) /* the poses differ, so sharing would have shown */
        assert_memory_not_equal(got[k], got[k - 1], sizeof(float) * 3 * f.n);
    /* Changing or resetting one face leaves the others as they were. */
    fm_face_reset(faces[0]);
    assert_int_equal(fm_face_set_action_unit(faces[1], "AU27", 1.0f, NULL), FM_OK);
    for (int k = 2; k < FACES; k++) {
        float *again = evaluate(faces[k], f.n);
        assert_memory_equal(again, got[k], sizeof(float) * 3 * f.n);
        free(again);
    }
    float *zero = evaluate(faces[0], f.n);
    assert_memory_equal(zero, f.rest, sizeof(float) * 3 * f.n);
    free(zero);
    for (int k = 0; k < FACES; k++) {
        free(got[k]);
        fm_face_destroy(faces[k]);
    }
    fm_test_fixture_close(&f);
}

static void reset_returns_the_face_to_rest(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face *face = new_face(&f);
    float *act = malloc(sizeof(float) * f.muscles);
    assert_non_null(act);
    pose_number(face, 3);
    assert_int_equal(fm_face_set_muscle(face, "eyelid_upper_r", -0.5f, NULL), FM_OK);
    fm_face_reset(face);
    assert_int_equal(fm_face_get_activations(face, act, f.muscles), FM_OK);
    for (uint32_t m = 0; m < f.muscles; m++)
        assert_float_equal(act[m], 0.0f, 0.0);
    float *p = evaluate(face, f.n);
    assert_memory_equal(p, f.rest, sizeof(float) * 3 * f.n);
    /* get_activations wants exactly the muscle count. */
    assert_int_equal(fm_face_get_activations(face, act, f.muscles - 1), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_get_activations(face, NULL, f.muscles), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_get_activations(NULL, act, f.muscles), FM_ERR_INVALID_ARG);
    fm_face_reset(NULL); /* no-ops */
    fm_face_destroy(NULL);
    fm_face_info info = {.struct_size = sizeof info};
    assert_int_equal(fm_face_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_get_info(face, NULL), FM_ERR_INVALID_ARG);
    free(p);
    free(act);
    fm_face_destroy(face);
    fm_test_fixture_close(&f);
}

/* ---- evaluation ----------------------------------------------------------------------------- */

#define GUARD 0xA5u

static void evaluating_disjoint_ranges_equals_evaluating_the_whole_face(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face *face = new_face(&f);
    pose_number(face, 2); /* horror: jaw, lids, brows, lips */
    float *whole = evaluate(face, f.n);
    const uint32_t n = f.n;
    const uint32_t cuts[][2] = {{0, 1},       {1, 300},       {300, 300},
                                {300, n / 2}, {n / 2, n - 1}, {n - 1, n}};
    unsigned char *buf = malloc(sizeof(float) * 3 * n), *joined = malloc(sizeof(float) * 3 * n);
    assert_non_null(buf);
    assert_non_null(joined);
    memset(joined, GUARD, sizeof(float) * 3 * n);
    for (size_t c = 0; c < COUNT_OF(cuts); c++) {
        uint32_t b = cuts[c][0], e = cuts[c][1];
        memset(buf, GUARD, sizeof(float) * 3 * n);
        assert_int_equal(fm_face_evaluate_range(face, b, e, (float *)(void *)buf, 12), FM_OK);
        for (uint32_t v = 0; v < n; v++) {
            const unsigned char *slot = buf + 12 * (size_t)v;
            if (v >= b && v < e) {
                assert_memory_equal(slot, whole + 3 * v, 12);
            } else {
                for (int k = 0; k < 12; k++) /* outside the range nothing is written */
                    assert_int_equal(slot[k], GUARD);
            }
        }
        assert_int_equal(fm_face_evaluate_range(face, b, e, (float *)(void *)joined, 12), FM_OK);
    }
    /* The ranges cover the mesh: together they are the whole evaluation, bit for bit. */
    assert_memory_equal(joined, whole, sizeof(float) * 3 * n);
    memset(buf, GUARD, sizeof(float) * 3 * n);
    assert_int_equal(fm_face_evaluate_range(face, 0, n + 1, (float *)(void *)buf, 12),
                     FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_face_evaluate_range(face, 5, 4, (float *)(void *)buf, 12),
                     FM_ERR_INDEX_RANGE);
    for (size_t k = 0; k < sizeof(float) * 3 * n; k++)
        assert_int_equal(buf[k], GUARD);
    free(buf);
    free(joined);
    free(whole);
    fm_face_destroy(face);
    fm_test_fixture_close(&f);
}

static void evaluate_with_stride_32_writes_only_xyz_of_each_slot(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face *face = new_face(&f);
    pose_number(face, 5);
    float *packed = evaluate(face, f.n);
    /* 32-byte slots, as in an interleaved vertex buffer (position, normal, uv). */
    unsigned char *wide = malloc(32 * (size_t)f.n);
    assert_non_null(wide);
    memset(wide, GUARD, 32 * (size_t)f.n);
    assert_int_equal(fm_face_evaluate(face, (float *)(void *)wide, 32), FM_OK);
    for (uint32_t v = 0; v < f.n; v++) {
        const unsigned char *slot = wide + 32 * (size_t)v;
        assert_memory_equal(slot, packed + 3 * v, 12);
        for (int k = 12; k < 32; k++)
            assert_int_equal(slot[k], GUARD);
    }
    /* The range form at stride 32 too. */
    memset(wide, GUARD, 32 * (size_t)f.n);
    assert_int_equal(fm_face_evaluate_range(face, 10, 20, (float *)(void *)wide, 32), FM_OK);
    for (uint32_t v = 0; v < f.n; v++) {
        const unsigned char *slot = wide + 32 * (size_t)v;
        for (int k = 0; k < 32; k++)
            if (!(v >= 10 && v < 20 && k < 12))
                assert_int_equal(slot[k], GUARD);
        if (v >= 10 && v < 20)
            assert_memory_equal(slot, packed + 3 * v, 12);
    }
    /* Strides under 12 or not a multiple of 4 are refused, with nothing written. */
    memset(wide, GUARD, 32 * (size_t)f.n);
    const uint32_t bad[] = {0, 8, 13, 14, 30};
    for (size_t k = 0; k < COUNT_OF(bad); k++) {
        assert_int_equal(fm_face_evaluate(face, (float *)(void *)wide, bad[k]), FM_ERR_BAD_STRIDE);
        assert_int_equal(fm_face_evaluate_range(face, 0, f.n, (float *)(void *)wide, bad[k]),
                         FM_ERR_BAD_STRIDE);
    }
    for (size_t k = 0; k < 32 * (size_t)f.n; k++)
        assert_int_equal(wide[k], GUARD);
    assert_int_equal(fm_face_evaluate(NULL, packed, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_evaluate(face, NULL, 12), FM_ERR_INVALID_ARG);
    free(wide);
    free(packed);
    fm_face_destroy(face);
    fm_test_fixture_close(&f);
}

/* ---- threads -------------------------------------------------------------------------------- */

enum { THREADS = 4, ROUNDS = 50 };

typedef struct job {
    const fm_face *face;
    uint32_t begin, end; /* for the range form; end 0: the whole face */
    float *out;
    fm_result result;
    int mismatches;
    const float *expected;
    uint32_t n;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    for (int round = 0; round < ROUNDS && j->result == FM_OK; round++) {
        if (j->end)
            j->result = fm_face_evaluate_range(j->face, j->begin, j->end, j->out, 12);
        else
            j->result = fm_face_evaluate(j->face, j->out, 12);
        if (!j->end && memcmp(j->out, j->expected, sizeof(float) * 3 * j->n) != 0)
            j->mismatches++;
    }
    return NULL;
}

/* A job evaluating face into out: all of it, checked against expected, or [begin, end). */
static job new_job(const fm_face *face, uint32_t begin, uint32_t end, float *out,
                   const float *expected, uint32_t n)
{
    job j = {.face = face, .begin = begin, .end = end, .out = out, .expected = expected, .n = n};
    j.result = FM_OK;
    j.mismatches = 0;
    return j;
}

/* Runs the THREADS jobs at once, one thread each; fails the test unless every thread starts
 * and joins and every job's evaluations returned FM_OK. */
static void run_jobs(job *jobs)
{
    pthread_t threads[THREADS];
    for (int t = 0; t < THREADS; t++)
        assert_int_equal(pthread_create(&threads[t], NULL, run_job, &jobs[t]), 0);
    for (int t = 0; t < THREADS; t++) {
        assert_int_equal(pthread_join(threads[t], NULL), 0);
        assert_int_equal(jobs[t].result, FM_OK);
    }
}

static void threads_evaluating_faces_over_one_rig_match_single_threaded(void **state)
{
    (void)state;
    FM_REQUIRE_THREADS();
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_test_fixture f;
        fm_test_fixture_open(&f, 0, mode, FM_TEST_EXPRESSIONS);
        fm_face *faces[THREADS];
        float *expected[THREADS];
        job jobs[THREADS];
        for (int t = 0; t < THREADS; t++) {
            faces[t] = new_face(&f);
            pose_number(faces[t], 2 * t + 1);
            expected[t] = evaluate(faces[t], f.n); /* single-threaded, before */
            float *out = malloc(sizeof(float) * 3 * f.n);
            assert_non_null(out);
            jobs[t] = new_job(faces[t], 0, 0, out, expected[t], f.n);
        }
        run_jobs(jobs);
        for (int t = 0; t < THREADS; t++) {
            assert_int_equal(jobs[t].mismatches, 0);
            assert_memory_equal(jobs[t].out, expected[t], sizeof(float) * 3 * f.n);
        }
        for (int t = 0; t < THREADS; t++) {
            free(jobs[t].out);
            free(expected[t]);
            fm_face_destroy(faces[t]);
        }
        fm_test_fixture_close(&f);
    }
}

static void threads_evaluating_ranges_of_one_face_match_single_threaded(void **state)
{
    (void)state;
    FM_REQUIRE_THREADS();
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face *face = new_face(&f);
    pose_number(face, 6);
    float *whole = evaluate(face, f.n);
    float *shared = malloc(sizeof(float) * 3 * f.n);
    assert_non_null(shared);
    memset(shared, GUARD, sizeof(float) * 3 * f.n);
    job jobs[THREADS];
    for (int t = 0; t < THREADS; t++) {
        uint32_t begin = f.n * (uint32_t)t / THREADS, end = f.n * (uint32_t)(t + 1) / THREADS;
        jobs[t] = new_job(face, begin, end, shared, whole, f.n); /* one buffer, disjoint slots */
        assert_true(jobs[t].end > jobs[t].begin);
    }
    run_jobs(jobs);
    assert_memory_equal(shared, whole, sizeof(float) * 3 * f.n);
    free(shared);
    free(whole);
    fm_face_destroy(face);
    fm_test_fixture_close(&f);
}

/* ---- the sequential default rig ------------------------------------------------------------- */

static void sequential_default_rig_builds_and_rests_at_intensity_0(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_SEQUENTIAL, FM_TEST_EXPRESSIONS);
    assert_int_equal(fm_test_muscles_info(f.layer).mode, FM_COMBINE_SEQUENTIAL);
    fm_face *face = new_face(&f);
    float *p = evaluate(face, f.n);
    assert_memory_equal(p, f.rest, sizeof(float) * 3 * f.n);
    free(p);
    for (uint32_t e = 0; e < fm_test_expressions_info(f.set).expression_count; e++) {
        fm_expression_desc d;
        fm_expression_desc_default(&d);
        assert_int_equal(fm_expressions_get(f.set, e, &d), FM_OK);
        assert_int_equal(fm_face_set_expression(face, d.name, 0.0f, NULL), FM_OK);
        p = evaluate(face, f.n);
        assert_memory_equal(p, f.rest, sizeof(float) * 3 * f.n);
        free(p);
        assert_int_equal(fm_face_set_expression(face, d.name, 1.0f, NULL), FM_OK);
        assert_int_equal(fm_face_set_expression(face, d.name, 0.0f, NULL), FM_OK);
        p = evaluate(face, f.n);
        assert_memory_equal(p, f.rest, sizeof(float) * 3 * f.n);
        free(p);
    }
    /* And it animates: surprise opens the jaw there too. */
    assert_int_equal(fm_face_set_expression(face, "surprise", 1.0f, NULL), FM_OK);
    p = evaluate(face, f.n);
    uint32_t chin = fm_test_landmark(f.mesh, "chin");
    assert_true(p[3 * chin + 1] < f.rest[3 * chin + 1] - 5e-3f);
    free(p);
    fm_face_destroy(face);
    fm_test_fixture_close(&f);
}

static void sequential_and_additive_agree_for_an_action_unit_of_one_muscle(void **state)
{
    (void)state;
    /* One muscle applied to the rest pose is the same in either mode; what may differ is
     * float rounding (positions < 0.125 m, ulp 7.5e-9 m): 1e-7 m is ~13 ulps. */
    fm_test_fixture add, seq;
    fm_test_fixture_open(&add, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_test_fixture_open(&seq, 0, FM_COMBINE_SEQUENTIAL, FM_TEST_EXPRESSIONS);
    fm_face *fa = new_face(&add), *fs = new_face(&seq);
    const char *units[] = {"AU12L", "AU1R", "AU15", "AU17", "AU18", "AU26", "AU45L"};
    for (size_t k = 0; k < COUNT_OF(units); k++) {
        fm_face_reset(fa);
        fm_face_reset(fs);
        assert_int_equal(fm_face_set_action_unit(fa, units[k], 0.7f, NULL), FM_OK);
        assert_int_equal(fm_face_set_action_unit(fs, units[k], 0.7f, NULL), FM_OK);
        float *a = evaluate(fa, add.n), *s = evaluate(fs, seq.n);
        double worst = 0.0, most = 0.0;
        for (uint32_t i = 0; i < 3 * add.n; i++) {
            worst = fmax(worst, fabs((double)a[i] - s[i]));
            most = fmax(most, fabs((double)a[i] - add.rest[i]));
        }
        if (!(worst < 1e-7))
            print_message("%s: modes differ by %.3g m\n", units[k], worst);
        assert_true(worst < 1e-7);
        assert_true(most > 5e-4);
        free(a);
        free(s);
    }
    fm_face_destroy(fa);
    fm_face_destroy(fs);
    fm_test_fixture_close(&add);
    fm_test_fixture_close(&seq);
}

/* ---- creation ------------------------------------------------------------------------------- */

/* What a face is made over: a rig and its expressions or NULL. */
typedef struct face_over {
    const fm_rig *rig;
    const fm_expressions *set;
} face_over;

/* A face over the face_over ctx, made with `allocator` (an fm_test_make_fn). */
static fm_result make_face(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    const face_over *over = ctx;
    fm_face *face = *made;
    fm_result r = create_face(over->rig, over->set, allocator, &face, err);
    *made = face;
    return r;
}

static void face_create_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    for (int with_set = 0; with_set < 2; with_set++) {
        face_over over = {f.rig, with_set ? f.set : NULL};
        fm_test_alloc ta;
        fm_error err;
        void *made;
        long n = fm_test_fail_each_allocation(&ta, 20, make_face, &over, &made, &err);
        fm_face *face = made;
        assert_true(n > 1);
        /* The face works, never allocates to evaluate, and frees everything it took. */
        if (with_set)
            assert_int_equal(fm_face_set_expression(face, "smile", 1.0f, NULL), FM_OK);
        long calls = ta.calls;
        float *p = evaluate(face, f.n);
        assert_int_equal(ta.calls, calls);
        free(p);
        fm_face_destroy(face);
        assert_int_equal(ta.live_blocks, 0);
        assert_int_equal(ta.live_bytes, 0);
    }
    fm_test_fixture_close(&f);
}

static void face_create_rejects_bad_descriptors_with_fm_face_create_named(void **state)
{
    (void)state;
    fm_test_fixture a, b;
    fm_test_fixture_open(&a, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_test_fixture_open(&b, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    static const struct {
        int rig, set; /* 0: none, 1: a's, 2: b's */
        uint32_t detail, reserved;
        const char *says;
    } cases[] = {
        {1, 2, 0, 0, "another rig"},
        {0, 1, 0, 0, "desc->rig is NULL"},
        {0, 0, 4, 0, "desc->detail must be 0 (default), 1, 2 or 3 (got 4)"},
        {1, 1, 0, 1, "desc->reserved must be 0 (got 1)"},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        const fm_test_fixture *rig_of[3] = {NULL, &a, &b};
        fm_face_desc d;
        fm_face_desc_default(&d);
        d.rig = cases[i].rig ? rig_of[cases[i].rig]->rig : NULL;
        d.expressions = cases[i].set ? rig_of[cases[i].set]->set : NULL;
        d.detail = cases[i].detail;
        d.reserved = cases[i].reserved;
        fm_face *face = (fm_face *)(uintptr_t)0x1;
        fm_error err;
        assert_int_equal(fm_face_create(&d, &face, &err), FM_ERR_INVALID_ARG);
        assert_null(face);
        assert_int_equal(err.code, FM_ERR_INVALID_ARG);
        assert_non_null(strstr(err.message, "fm_face_create: "));
        if (!strstr(err.message, cases[i].says))
            fail_msg("case %zu: \"%s\" does not say \"%s\"", i, err.message, cases[i].says);
    }
    fm_error err;
    assert_int_equal(fm_face_create(NULL, NULL, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_face_create: out"));
    fm_face_desc d;
    fm_face_desc_default(&d);
    d.struct_size = 2;
    fm_face *face = (fm_face *)(uintptr_t)0x1;
    assert_int_equal(fm_face_create(&d, &face, &err), FM_ERR_INVALID_ARG);
    assert_null(face);
    assert_non_null(strstr(err.message, "fm_face_create: desc->struct_size is 2"));
    fm_test_fixture_close(&a);
    fm_test_fixture_close(&b);
}

/* ---- a face over a caller's rig ------------------------------------------------------------- */

static void face_over_a_custom_rig_resolves_action_units_by_channel_weight(void **state)
{
    (void)state;
    /* Two linear muscles (range [0, 1]) on a grid; one action unit drives them with weights
     * 0.4 and 2.0. At AU value 0.5 they get 0.2 and 1.0; at 0.75, 0.3 and 1.5 clamped to 1. */
    fm_mesh *mesh = fm_test_grid(8, 0.5f);
    fm_muscle_desc ms[2];
    const char *names[2] = {"lift", "pull"};
    for (int i = 0; i < 2; i++) {
        fm_muscle_desc_default(&ms[i], FM_MUSCLE_LINEAR);
        ms[i].name = names[i];
        ms[i].origin[0] = (float)(2 * i - 1);
        ms[i].target[0] = (float)(2 * i - 1);
        ms[i].target[1] = 1.0f;
        ms[i].radius = 1.5f;
    }
    fm_muscles *layer = fm_test_layer(mesh, ms, 2, FM_COMBINE_ADDITIVE);
    const char *channels[2] = {"pull", "lift"};
    const float weights[2] = {2.0f, 0.4f};
    fm_action_unit_desc au = fm_test_action_unit("both", channels, weights, 2);
    fm_rig *rig = fm_test_rig(layer, &au, 1);
    fm_face *face = NULL;
    assert_int_equal(create_face(rig, NULL, NULL, &face, NULL), FM_OK);
    float act[2];
    assert_int_equal(fm_face_set_action_unit(face, "both", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(face, act, 2), FM_OK);
    assert_float_equal(act[0], 0.2, 1e-7); /* float products of exact-ish values */
    assert_float_equal(act[1], 1.0f, 0.0);
    assert_int_equal(fm_face_set_action_unit(face, "both", 0.75f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(face, act, 2), FM_OK);
    assert_float_equal(act[0], 0.3, 1e-7);
    assert_float_equal(act[1], 1.0f, 0.0); /* 1.5 clamped */
    /* The muscle's own value adds before the clamp: 0.3 + 0.5 = 0.8. */
    assert_int_equal(fm_face_set_muscle(face, "lift", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(face, act, 2), FM_OK);
    assert_float_equal(act[0], 0.8, 1e-7);
    /* The face evaluates exactly as the layer does at those activations. */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *a = malloc(sizeof(float) * 3 * n), *b = malloc(sizeof(float) * 3 * n);
    assert_non_null(a);
    assert_non_null(b);
    assert_int_equal(fm_face_evaluate(face, a, 12), FM_OK);
    assert_int_equal(fm_muscles_evaluate(layer, act, 2, b, 12), FM_OK);
    assert_memory_equal(a, b, sizeof(float) * 3 * n);
    free(a);
    free(b);
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

/* An fm_error as a failed call would leave it. */
static void dirty(fm_error *err)
{
    err->code = FM_ERR_RANGE;
    snprintf(err->message, sizeof err->message, "left over");
}

static void assert_clear(const fm_error *err)
{
    assert_int_equal(err->code, FM_OK);
    assert_string_equal(err->message, "");
}

static void successful_calls_clear_the_error(void **state)
{
    (void)state;
    fm_error err;
    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    fm_rig *rig;
    dirty(&err);
    assert_int_equal(fm_rig_create_default(&rd, &rig, &err), FM_OK);
    assert_clear(&err);
    fm_expressions *set;
    dirty(&err);
    assert_int_equal(fm_expressions_create(rig, NULL, &set, &err), FM_OK);
    assert_clear(&err);
    fm_face *face;
    dirty(&err);
    assert_int_equal(create_face(rig, set, NULL, &face, &err), FM_OK);
    assert_clear(&err);
    dirty(&err);
    assert_int_equal(fm_face_set_expression(face, "smile", 0.5f, &err), FM_OK);
    assert_clear(&err);
    dirty(&err);
    assert_int_equal(fm_face_set_action_unit(face, "AU1", 0.5f, &err), FM_OK);
    assert_clear(&err);
    dirty(&err);
    assert_int_equal(fm_face_set_muscle(face, "jaw", 0.5f, &err), FM_OK);
    assert_clear(&err);
    float values[128] = {0};
    uint32_t units = fm_test_rig_info(rig).action_unit_count;
    assert_in_range(units, 1, COUNT_OF(values));
    dirty(&err);
    assert_int_equal(fm_face_set_action_units(face, values, units, &err), FM_OK);
    assert_clear(&err);
    const char *one[1] = {"AU2"};
    const float v[1] = {0.5f};
    fm_expression_desc d = fm_test_expression("brow_up", one, v, 1);
    dirty(&err);
    assert_int_equal(fm_expressions_add(set, &d, &err), FM_OK);
    assert_clear(&err);
    fm_face_destroy(face);
    fm_expressions_destroy(set);
    fm_rig_destroy(rig);
}

static void inputs_at_the_ends_of_their_ranges_are_accepted_and_just_beyond_rejected(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_error err;
    /* Expression weights and AU values: [0, 1], both ends included. */
    assert_int_equal(fm_face_set_expression(f.face, "smile", 1.0f, &err), FM_OK);
    assert_int_equal(fm_face_set_expression(f.face, "smile", 0.0f, &err), FM_OK);
    assert_int_equal(fm_face_set_expression(f.face, "smile", nextafterf(1.0f, 2.0f), &err),
                     FM_ERR_RANGE);
    assert_int_equal(fm_face_set_expression(f.face, "smile", -0x1p-149f, &err), FM_ERR_RANGE);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", 1.0f, &err), FM_OK);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", 0.0f, &err), FM_OK);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", nextafterf(1.0f, 2.0f), &err),
                     FM_ERR_RANGE);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", -0x1p-149f, &err), FM_ERR_RANGE);
    /* A muscle's own value: its activation range, [0, 1.5] for the displacement muscles and
     * [-0.5, 1] for the lids (manual 9.2). */
    assert_int_equal(fm_face_set_muscle(f.face, "zygomatic_major_l", 1.5f, &err), FM_OK);
    assert_int_equal(fm_face_set_muscle(f.face, "zygomatic_major_l", nextafterf(1.5f, 2.0f), &err),
                     FM_ERR_RANGE);
    assert_int_equal(fm_face_set_muscle(f.face, "eyelid_upper_l", -0.5f, &err), FM_OK);
    assert_int_equal(fm_face_set_muscle(f.face, "eyelid_upper_l", nextafterf(-0.5f, -1.0f), &err),
                     FM_ERR_RANGE);
    assert_int_equal(fm_face_set_muscle(f.face, "eyelid_upper_l", 1.0f, &err), FM_OK);
    assert_int_equal(fm_face_set_muscle(f.face, "eyelid_upper_l", nextafterf(1.0f, 2.0f), &err),
                     FM_ERR_RANGE);
    fm_test_fixture_close(&f);
}

static void new_face_clamps_rest_activations_to_each_muscle_range(void **state)
{
    (void)state;
    /* A muscle whose range is [0.25, 1]: with every input 0 the mixing rule clamps its
     * activation to 0.25, from the moment the face exists. */
    fm_mesh *mesh = fm_test_grid(4, 0.5f);
    fm_muscle_desc m;
    fm_muscle_desc_default(&m, FM_MUSCLE_LINEAR);
    m.name = "tonic";
    m.target[1] = 1.0f;
    m.min_activation = 0.25f;
    fm_muscles *layer = fm_test_layer(mesh, &m, 1, FM_COMBINE_ADDITIVE);
    fm_rig *rig = fm_test_rig(layer, NULL, 0);
    fm_face *face = NULL;
    assert_int_equal(create_face(rig, NULL, NULL, &face, NULL), FM_OK);
    float act = -1.0f;
    assert_int_equal(fm_face_get_activations(face, &act, 1), FM_OK);
    assert_float_equal(act, 0.25f, 0.0);
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void setters_ignore_expressions_added_after_the_face_until_one_is_set(void **state)
{
    (void)state;
    /* An expression added after the face was made has weight 0 on that face: setting an AU
     * (which makes no room for the new weight) must resolve exactly as without it. */
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    uint32_t n = f.muscles;
    float before[64], after[64];
    assert_in_range(n, 1, COUNT_OF(before));
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, before, n), FM_OK);
    const char *units[1] = {"AU12"};
    const float values[1] = {1.0f};
    fm_expression_desc d = fm_test_expression("late", units, values, 1);
    assert_int_equal(fm_expressions_add(f.set, &d, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, after, n), FM_OK);
    assert_memory_equal(before, after, n * sizeof(float));
    fm_face_reset(f.face);
    assert_int_equal(fm_face_set_expression(f.face, "late", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, after, n), FM_OK);
    assert_memory_equal(before, after, n * sizeof(float)); /* AU12 at 0.5 either way */
    fm_test_fixture_close(&f);
}

/* ---- the ready face ------------------------------------------------------------------------- */

/* The ready face's rest positions and posed positions, with its mesh. */
typedef struct ready {
    fm_face *face;
    fm_face_info info;
    const fm_mesh *mesh;
    float *rest, *pos;
} ready;

static void open_ready(ready *r)
{
    fm_error err;
    r->face = (fm_face *)(uintptr_t)0x1;
    if (fm_face_create(NULL, &r->face, &err) != FM_OK)
        fail_msg("%s", err.message);
    r->info = fm_test_face_info(r->face);
    r->mesh = fm_test_rig_info(r->info.rig).mesh;
    r->rest = fm_test_positions(r->mesh);
    r->pos = malloc(sizeof(float) * 3 * r->info.vertex_count);
    assert_non_null(r->pos);
}

static void close_ready(ready *r)
{
    free(r->rest);
    free(r->pos);
    fm_face_destroy(r->face);
}

static void the_ready_face_holds_the_default_rig_expressions_and_visemes(void **state)
{
    (void)state;
    ready r;
    open_ready(&r);
    fm_rig_info rig = fm_test_rig_info(r.info.rig);
    assert_int_equal(r.info.vertex_count, fm_test_mesh_info(rig.mesh).vertex_count);
    assert_int_equal(r.info.vertex_count, 2682); /* the built-in face at detail 2 */
    assert_int_equal(r.info.muscle_count, rig.muscle_count);
    assert_int_equal(r.info.action_unit_count, rig.action_unit_count);
    assert_int_equal(fm_test_muscles_info(rig.muscles).mode, FM_COMBINE_ADDITIVE);
    assert_non_null(r.info.expressions);
    assert_ptr_equal(fm_test_expressions_info(r.info.expressions).rig, r.info.rig);
    assert_int_equal(r.info.expression_count,
                     fm_test_expressions_info(r.info.expressions).expression_count);
    uint32_t smile;
    assert_int_equal(fm_expressions_find(r.info.expressions, "smile", &smile), FM_OK);
    assert_non_null(r.info.phonemes);
    fm_phonemes_info ph = {.struct_size = sizeof ph};
    assert_int_equal(fm_phonemes_get_info(r.info.phonemes, &ph), FM_OK);
    assert_ptr_equal(ph.rig, r.info.rig);
    assert_int_equal(r.info.reserved, 0);
    /* It starts at rest. */
    assert_int_equal(fm_face_evaluate(r.face, r.pos, 12), FM_OK);
    assert_memory_equal(r.pos, r.rest, sizeof(float) * 3 * r.info.vertex_count);
    close_ready(&r);
    /* A face over a caller's rig has no visemes of its own. */
    fm_test_fixture f;
    fm_test_fixture_open(&f, 1, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    fm_face_info info = fm_test_face_info(f.face);
    assert_null(info.phonemes);
    assert_null(info.expressions);
    assert_int_equal(info.expression_count, 0);
    assert_ptr_equal(info.rig, f.rig);
    fm_test_fixture_close(&f);
}

static void the_ready_face_smiles(void **state)
{
    (void)state;
    ready r;
    open_ready(&r);
    fm_error err;
    if (fm_face_set_expression(r.face, "smile", 0.8f, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_face_evaluate(r.face, r.pos, 12), FM_OK);
    /* Both mouth corners rise and draw out sideways, by a millimetre or more each way, and
     * mirror each other (the face and the smile are symmetric). */
    uint32_t left = fm_test_landmark(r.mesh, "mouth_corner_l");
    uint32_t right = fm_test_landmark(r.mesh, "mouth_corner_r");
    double rise_l = (double)r.pos[3 * left + 1] - r.rest[3 * left + 1];
    double rise_r = (double)r.pos[3 * right + 1] - r.rest[3 * right + 1];
    double out_l = (double)r.pos[3 * left] - r.rest[3 * left];
    double out_r = (double)r.rest[3 * right] - r.pos[3 * right];
    print_message("smile 0.8: corners rise %.2f / %.2f mm, draw out %.2f / %.2f mm\n",
                  1000.0 * rise_l, 1000.0 * rise_r, 1000.0 * out_l, 1000.0 * out_r);
    assert_true(rise_l > 0.001);
    assert_true(out_l > 0.001);
    assert_float_equal(rise_r, rise_l, 1e-6);
    assert_float_equal(out_r, out_l, 1e-6);
    close_ready(&r);
}

static void the_ready_face_speaks_with_its_own_visemes(void **state)
{
    (void)state;
    ready r;
    open_ready(&r);
    fm_track *track = NULL;
    fm_error err;
    if (fm_track_create(r.info.phonemes, NULL, &track, &err) != FM_OK)
        fail_msg("%s", err.message);
    uint32_t aa;
    assert_int_equal(fm_phoneme_find("AA", &aa, NULL, NULL), FM_OK);
    assert_int_equal(fm_track_add_phoneme(track, 0.0, 0.4, aa, 1.0f, NULL), FM_OK);
    if (fm_face_set_track(r.face, track, 0.2, &err) != FM_OK)
        fail_msg("%s", err.message);
    /* The jaw opens: AA's AU26 is 1, which drives the jaw muscle at 0.5 (manual 9.3), less
     * the rest's small share; the chin drops by 5 mm or more. */
    uint32_t jaw;
    assert_int_equal(fm_muscles_find(fm_test_rig_info(r.info.rig).muscles, "jaw", &jaw), FM_OK);
    float *act = malloc(sizeof(float) * r.info.muscle_count);
    assert_non_null(act);
    assert_int_equal(fm_face_get_activations(r.face, act, r.info.muscle_count), FM_OK);
    print_message("AA: jaw at %.3f\n", (double)act[jaw]);
    assert_true(act[jaw] > 0.45f);
    assert_int_equal(fm_face_evaluate(r.face, r.pos, 12), FM_OK);
    uint32_t chin = fm_test_landmark(r.mesh, "chin");
    assert_true(r.pos[3 * chin + 1] < r.rest[3 * chin + 1] - 0.005f);
    /* And it smiles while it talks. */
    assert_int_equal(fm_face_set_expression(r.face, "smile", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(r.face, act, r.info.muscle_count), FM_OK);
    uint32_t zyg;
    assert_int_equal(
        fm_muscles_find(fm_test_rig_info(r.info.rig).muscles, "zygomatic_major_l", &zyg), FM_OK);
    assert_true(act[zyg] > 0.5f);
    assert_true(act[jaw] > 0.45f);
    free(act);
    fm_track_destroy(track);
    close_ready(&r);
}

/* A ready face (no rig) built with `allocator` (an fm_test_make_fn); ctx is the detail. A
 * failure must name the function called. */
static fm_result make_ready_face(void *ctx, const fm_allocator *allocator, void **made,
                                 fm_error *err)
{
    fm_face_desc d;
    fm_face_desc_default(&d);
    d.detail = *(const uint32_t *)ctx;
    d.allocator = allocator;
    fm_face *face = *made;
    fm_result r = fm_face_create(&d, &face, err);
    *made = face;
    if (r != FM_OK && err && strncmp(err->message, "fm_face_create: ", 16) != 0)
        fail_msg("the message does not name fm_face_create: \"%s\"", err->message);
    return r;
}

static void the_ready_face_frees_everything_it_built_and_fails_cleanly(void **state)
{
    (void)state;
    const uint32_t detail = 1;
    /* Everything it builds goes through the desc's allocator, and comes back on destroy. */
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    void *made = NULL;
    assert_int_equal(make_ready_face((void *)&detail, &ta.hooks, &made, NULL), FM_OK);
    assert_true(ta.live_blocks > 4); /* the face, rig, mesh, layer, expressions, visemes */
    assert_int_equal(fm_test_face_info(made).vertex_count, 1570);
    fm_face_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
    /* Failing each allocation in turn leaks nothing and reports out of memory. */
    fm_error err;
    long n = fm_test_fail_each_allocation(&ta, 1000, make_ready_face, (void *)&detail, &made, &err);
    print_message("the ready face makes %ld allocations\n", n - 1);
    assert_true(n > 6);
    assert_int_equal(fm_face_set_expression(made, "smile", 1.0f, NULL), FM_OK);
    fm_face_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
}

/* ---- descriptors and info structs of any size ---------------------------------------------- */

static void fields_past_a_truncated_struct_size_take_their_defaults(void **state)
{
    (void)state;
    /* Ending before `allocator`: a failing allocator is not used; `detail` before it is read. */
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 1);
    fm_face_desc d;
    fm_face_desc_default(&d);
    d.struct_size = offsetof(fm_face_desc, allocator);
    d.detail = 1;
    d.allocator = &ta.hooks;
    fm_face *face = NULL;
    fm_error err;
    if (fm_face_create(&d, &face, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(ta.calls, 0);
    assert_int_equal(fm_test_face_info(face).vertex_count, 1570);
    fm_face_destroy(face);
    /* Ending before `expressions`: a face over the rig without them. */
    fm_test_fixture f;
    fm_test_fixture_open(&f, 1, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face_desc_default(&d);
    d.struct_size = offsetof(fm_face_desc, expressions);
    d.rig = f.rig;
    d.expressions = f.set;
    assert_int_equal(fm_face_create(&d, &face, &err), FM_OK);
    fm_face_info info = fm_test_face_info(face);
    assert_ptr_equal(info.rig, f.rig);
    assert_null(info.expressions);
    assert_null(info.phonemes);
    assert_int_equal(fm_face_set_expression(face, "smile", 0.5f, &err), FM_ERR_NOT_FOUND);
    fm_face_destroy(face);
    fm_test_fixture_close(&f);
}

typedef struct newer_face_desc {
    fm_face_desc known;
    uint64_t unknown; /* a field of a newer header */
} newer_face_desc;

static void a_larger_struct_size_is_read_when_its_tail_is_zero_and_refused_otherwise(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 1, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    newer_face_desc d;
    memset(&d, 0, sizeof d);
    fm_face_desc_default(&d.known);
    d.known.struct_size = sizeof d;
    d.known.rig = f.rig;
    d.known.expressions = f.set;
    fm_face *face = NULL;
    fm_error err;
    if (fm_face_create(&d.known, &face, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_ptr_equal(fm_test_face_info(face).expressions, f.set);
    fm_face_destroy(face);
    d.unknown = 0x100;
    face = (fm_face *)(uintptr_t)0x1;
    assert_int_equal(fm_face_create(&d.known, &face, &err), FM_ERR_INVALID_ARG);
    assert_null(face);
    assert_non_null(strstr(err.message, "fm_face_create"));
    assert_non_null(strstr(err.message, "newer header"));
    fm_test_fixture_close(&f);
}

static void face_info_writes_no_further_than_its_struct_size(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 1, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_face_info info;
    memset(&info, 0xAB, sizeof info);
    info.struct_size = offsetof(fm_face_info, rig);
    assert_int_equal(fm_face_get_info(f.face, &info), FM_OK);
    assert_int_equal(info.struct_size, offsetof(fm_face_info, rig));
    assert_int_equal(info.vertex_count, f.n);
    assert_int_equal(info.muscle_count, f.muscles);
    assert_int_equal(info.action_unit_count, fm_test_rig_info(f.rig).action_unit_count);
    assert_int_equal(info.expression_count, fm_test_expressions_info(f.set).expression_count);
    assert_int_equal(info.reserved, 0);
    const unsigned char *tail = (const unsigned char *)&info + offsetof(fm_face_info, rig);
    for (size_t k = 0; k < sizeof info - offsetof(fm_face_info, rig); k++)
        assert_int_equal(tail[k], 0xAB);
    info.struct_size = 3;
    assert_int_equal(fm_face_get_info(f.face, &info), FM_ERR_INVALID_ARG);
    fm_test_fixture_close(&f);
}

static void a_misaligned_buffer_is_refused_with_nothing_written(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 1, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    assert_int_equal(fm_face_set_expression(f.face, "smile", 1.0f, NULL), FM_OK);
    size_t bytes = sizeof(float) * 3 * f.n + 4;
    unsigned char *buf = malloc(bytes);
    assert_non_null(buf);
    memset(buf, GUARD, bytes);
    for (size_t offset = 1; offset < 4; offset++) {
        float *out = (float *)(void *)(buf + offset);
        assert_int_equal(fm_face_evaluate(f.face, out, 12), FM_ERR_MISALIGNED);
        assert_int_equal(fm_face_evaluate_range(f.face, 0, f.n, out, 12), FM_ERR_MISALIGNED);
        assert_int_equal(fm_face_evaluate_range(f.face, 2, 1, out, 12), FM_ERR_MISALIGNED);
        /* A bad stride is told first. */
        assert_int_equal(fm_face_evaluate(f.face, out, 13), FM_ERR_BAD_STRIDE);
    }
    for (size_t k = 0; k < bytes; k++)
        assert_int_equal(buf[k], GUARD);
    /* Aligned at 4, the same buffer is fine. */
    assert_int_equal(fm_face_evaluate(f.face, (float *)(void *)(buf + 4), 12), FM_OK);
    free(buf);
    fm_test_fixture_close(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_ready_face_holds_the_default_rig_expressions_and_visemes),
        cmocka_unit_test(the_ready_face_smiles),
        cmocka_unit_test(the_ready_face_speaks_with_its_own_visemes),
        cmocka_unit_test(the_ready_face_frees_everything_it_built_and_fails_cleanly),
        cmocka_unit_test(fields_past_a_truncated_struct_size_take_their_defaults),
        cmocka_unit_test(a_larger_struct_size_is_read_when_its_tail_is_zero_and_refused_otherwise),
        cmocka_unit_test(face_info_writes_no_further_than_its_struct_size),
        cmocka_unit_test(a_misaligned_buffer_is_refused_with_nothing_written),
        cmocka_unit_test(successful_calls_clear_the_error),
        cmocka_unit_test(inputs_at_the_ends_of_their_ranges_are_accepted_and_just_beyond_rejected),
        cmocka_unit_test(faces_over_one_rig_hold_independent_state),
        cmocka_unit_test(reset_returns_the_face_to_rest),
        cmocka_unit_test(evaluating_disjoint_ranges_equals_evaluating_the_whole_face),
        cmocka_unit_test(evaluate_with_stride_32_writes_only_xyz_of_each_slot),
        cmocka_unit_test(threads_evaluating_faces_over_one_rig_match_single_threaded),
        cmocka_unit_test(threads_evaluating_ranges_of_one_face_match_single_threaded),
        cmocka_unit_test(sequential_default_rig_builds_and_rests_at_intensity_0),
        cmocka_unit_test(sequential_and_additive_agree_for_an_action_unit_of_one_muscle),
        cmocka_unit_test(face_create_fails_cleanly_when_allocation_fails),
        cmocka_unit_test(face_create_rejects_bad_descriptors_with_fm_face_create_named),
        cmocka_unit_test(face_over_a_custom_rig_resolves_action_units_by_channel_weight),
        cmocka_unit_test(new_face_clamps_rest_activations_to_each_muscle_range),
        cmocka_unit_test(setters_ignore_expressions_added_after_the_face_until_one_is_set),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
