/* Expressions (lib/rig/expression.c, lib/rig/default_expressions.c) and the face's mixing of
 * them (lib/face/face.c): the built-in set and what each expression does to the landmarks, the
 * blink, rest at intensity 0, symmetry, linear blending, the mixing rule, expressions added at
 * run time, every rejected input leaving the face and the set as they were, and the
 * descriptors of API 0.2 (NULL, truncated and larger struct sizes, the built-in switch, initial
 * expressions). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* Landmark motions asked for are millimetres (2e-3 m, 5e-3 m): far above float noise. */
#define MM 1e-3
/* "Does not move": at most 1 um, a few hundred ulps of a position (ulp 7.5e-9 m at 0.1 m). */
#define STAYS 1e-6
/* Mirror tolerance of the issue: 1e-5 of the face's height (about 2 um). */
#define MIRROR_REL 1e-5

static const char *const BUILTIN[] = {"neutral",  "smile", "frown",     "horror",
                                      "surprise", "kiss",  "happiness", "sadness",
                                      "anger",    "fear",  "disgust",   "smirk"};

/* ---- helpers ------------------------------------------------------------------------------ */

#define assert_in_closed_range(x, lo, hi)                                                          \
    do {                                                                                           \
        double x_ = (x), lo_ = (lo), hi_ = (hi);                                                   \
        if (!(x_ >= lo_ && x_ <= hi_))                                                             \
            fail_msg("%s is %.9g, outside [%.9g, %.9g]", #x, x_, lo_, hi_);                        \
    } while (0)

static uint32_t expression_count(const fm_expressions *set)
{
    return fm_test_expressions_info(set).expression_count;
}

static uint32_t unit_count(const fm_rig *rig) { return fm_test_rig_info(rig).action_unit_count; }

/* Expression i of the set (the test fails on an error). */
static fm_expression_desc expression_at(const fm_expressions *set, uint32_t i)
{
    fm_expression_desc d;
    fm_expression_desc_default(&d);
    assert_int_equal(fm_expressions_get(set, i, &d), FM_OK);
    return d;
}

/* Action unit i of the rig (the test fails on an error). */
static fm_action_unit_desc unit_at(const fm_rig *rig, uint32_t i)
{
    fm_action_unit_desc d;
    fm_action_unit_desc_default(&d);
    assert_int_equal(fm_rig_get_action_unit(rig, i, &d), FM_OK);
    return d;
}

/* Muscle m of the layer as built (the test fails on an error). */
static fm_muscle_desc muscle_at(const fm_muscles *layer, uint32_t m)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
    assert_int_equal(fm_muscles_get_muscle(layer, m, &d, NULL), FM_OK);
    return d;
}

/* An expression set over rig from desc, or NULL with the code in *r (err filled). */
static fm_expressions *try_create(const fm_rig *rig, const fm_expressions_desc *desc, fm_result *r,
                                  fm_error *err)
{
    fm_expressions *set = (fm_expressions *)(uintptr_t)0x1;
    *r = fm_expressions_create(rig, desc, &set, err);
    if (*r == FM_OK)
        assert_non_null(set);
    else
        assert_null(set);
    return set;
}

/* An empty set over rig, allocated through `allocator` (may be NULL). */
static fm_expressions *empty_set(const fm_rig *rig, const fm_allocator *allocator)
{
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.builtin = 0;
    d.allocator = allocator;
    fm_expressions *set = NULL;
    fm_error err;
    fm_result r = fm_expressions_create(rig, &d, &set, &err);
    if (r != FM_OK)
        fail_msg("%s", err.message);
    return set;
}

static void set_expression(fm_test_fixture *f, const char *name, float weight)
{
    fm_error err;
    fm_result r = fm_face_set_expression(f->face, name, weight, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
}

/* Poses one expression alone at `weight` into f->pos. */
static void pose(fm_test_fixture *f, const char *name, float weight)
{
    fm_face_reset(f->face);
    set_expression(f, name, weight);
    assert_int_equal(fm_face_evaluate(f->face, f->pos, 12), FM_OK);
}

/* The landmark's displacement from rest along one axis, in the last pose. */
static double delta(const fm_test_fixture *f, const char *name, int axis)
{
    uint32_t v = fm_test_landmark(f->mesh, name);
    return (double)f->pos[3 * v + axis] - f->rest[3 * v + axis];
}

static double distance(const float *p, uint32_t a, uint32_t b)
{
    double dx = (double)p[3 * a] - p[3 * b], dy = (double)p[3 * a + 1] - p[3 * b + 1];
    double dz = (double)p[3 * a + 2] - p[3 * b + 2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

static uint32_t muscle(const fm_test_fixture *f, const char *name)
{
    uint32_t m;
    assert_int_equal(fm_muscles_find(f->layer, name, &m), FM_OK);
    return m;
}

/* ---- the built-in set ---------------------------------------------------------------------- */

static void builtin_expressions_exist(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_expressions_info info = fm_test_expressions_info(f.set);
    assert_int_equal(info.expression_count, COUNT_OF(BUILTIN));
    assert_ptr_equal(info.rig, f.rig);
    for (size_t k = 0; k < COUNT_OF(BUILTIN); k++) {
        uint32_t i = UINT32_MAX;
        assert_int_equal(fm_expressions_find(f.set, BUILTIN[k], &i), FM_OK);
        fm_expression_desc d = expression_at(f.set, i);
        assert_string_equal(d.name, BUILTIN[k]);
        /* Each names action units of the rig, once each, with values in [0, 1]. */
        for (uint32_t a = 0; a < d.count; a++) {
            uint32_t u;
            assert_int_equal(fm_rig_find_action_unit(f.rig, d.action_units[a], &u), FM_OK);
            assert_in_closed_range(d.values[a], 0.0, 1.0);
            for (uint32_t b = 0; b < a; b++)
                assert_string_not_equal(d.action_units[a], d.action_units[b]);
        }
        if (strcmp(BUILTIN[k], "neutral") == 0)
            assert_int_equal(d.count, 0);
        else
            assert_true(d.count > 0);
    }
    uint32_t i;
    assert_int_equal(fm_expressions_find(f.set, "grin", &i), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_expressions_find(f.set, "Smile", &i), FM_ERR_NOT_FOUND);
    fm_expression_desc d;
    fm_expression_desc_default(&d);
    assert_int_equal(fm_expressions_get(f.set, expression_count(f.set), &d), FM_ERR_INDEX_RANGE);
    fm_test_fixture_close(&f);
}

/* A small rig of its own: one muscle on a grid and the action units named in `units` (NULL
 * ends the list), each driving it. */
typedef struct small_rig {
    fm_mesh *mesh;
    fm_muscles *layer;
    fm_rig *rig;
} small_rig;

static void open_small_rig(small_rig *s, const char *const *units)
{
    s->mesh = fm_test_grid(4, 0.5f);
    fm_muscle_desc md;
    fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
    md.name = "lift";
    md.target[1] = 1.0f;
    s->layer = fm_test_layer(s->mesh, &md, 1, FM_COMBINE_ADDITIVE);
    static const char *const muscles[1] = {"lift"};
    static const float weights[1] = {1.0f};
    fm_action_unit_desc au[8];
    uint32_t n = 0;
    while (units && units[n]) {
        assert_true(n < COUNT_OF(au));
        au[n] = fm_test_action_unit(units[n], muscles, weights, 1);
        n++;
    }
    s->rig = fm_test_rig(s->layer, au, n);
}

static void close_small_rig(small_rig *s)
{
    fm_rig_destroy(s->rig);
    fm_muscles_destroy(s->layer);
    fm_mesh_destroy(s->mesh);
}

/* How often `needle` occurs in `text`. */
static int occurrences(const char *text, const char *needle)
{
    int n = 0;
    for (const char *at = strstr(text, needle); at; at = strstr(at + 1, needle))
        n++;
    return n;
}

static void builtin_set_on_a_custom_rig_names_every_missing_unit_at_once(void **state)
{
    (void)state;
    /* The rig has AU6 and AU12 only. Every other unit the table uses is named, each once, in
     * the table's order, under the function the caller called. */
    static const char *const units[] = {"AU6", "AU12", NULL};
    small_rig sr;
    open_small_rig(&sr, units);
    fm_error err;
    fm_result r;
    fm_expressions *set = try_create(sr.rig, NULL, &r, &err);
    assert_null(set);
    assert_int_equal(r, FM_ERR_NOT_FOUND);
    assert_int_equal(err.code, FM_ERR_NOT_FOUND);
    assert_string_equal(err.message,
                        "fm_expressions_create: the built-in expressions need action units this "
                        "rig lacks: AU4, AU15, AU17, AU1, AU5, AU20, AU16, AU27, AU2, AU26, AU18, "
                        "AU22, AU25, AU7, AU23, AU24, AU9, AU10, AU12L, AU14L (set desc->builtin "
                        "to 0 for an empty set)");
    assert_null(strstr(err.message, "fm_expressions_add"));
    assert_int_equal(occurrences(err.message, "AU1,"), 1);
    assert_int_equal(occurrences(err.message, "AU4,"), 1);
    assert_null(strstr(err.message, "AU6"));
    assert_null(strstr(err.message, "AU12,"));
    close_small_rig(&sr);
    /* With no action unit at all, the first two join the list. */
    open_small_rig(&sr, NULL);
    set = try_create(sr.rig, NULL, &r, &err);
    assert_int_equal(r, FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "lacks: AU12, AU6, AU4, AU15,"));
    assert_non_null(strstr(err.message, "AU12L, AU14L (set desc->builtin to 0"));
    close_small_rig(&sr);
}

static void builtin_0_gives_an_empty_set_on_any_rig(void **state)
{
    (void)state;
    small_rig sr;
    open_small_rig(&sr, NULL);
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.builtin, 1);
    assert_null(d.expressions);
    assert_int_equal(d.expression_count, 0);
    assert_null(d.allocator);
    d.builtin = 0;
    fm_error err;
    fm_result r;
    fm_expressions *set = try_create(sr.rig, &d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    fm_expressions_info info = fm_test_expressions_info(set);
    assert_int_equal(info.expression_count, 0);
    assert_ptr_equal(info.rig, sr.rig);
    fm_expressions_destroy(set);
    /* builtin is a switch: 0 or 1. */
    d.builtin = 2;
    set = try_create(sr.rig, &d, &r, &err);
    assert_int_equal(r, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_create: desc->builtin must be 0 or 1"));
    close_small_rig(&sr);
}

static void null_desc_gives_the_builtin_set_as_the_default_desc_does(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    fm_error err;
    fm_result r;
    fm_expressions *a = try_create(rig, NULL, &r, &err);
    assert_int_equal(r, FM_OK);
    fm_expressions *b = try_create(rig, &d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(expression_count(a), COUNT_OF(BUILTIN));
    assert_int_equal(expression_count(b), COUNT_OF(BUILTIN));
    for (uint32_t i = 0; i < COUNT_OF(BUILTIN); i++) {
        fm_expression_desc x = expression_at(a, i), y = expression_at(b, i);
        assert_string_equal(x.name, BUILTIN[i]);
        assert_string_equal(y.name, BUILTIN[i]);
        assert_int_equal(x.count, y.count);
        assert_memory_equal(x.values, y.values, sizeof(float) * x.count);
    }
    fm_expressions_destroy(a);
    fm_expressions_destroy(b);
    fm_rig_destroy(rig);
}

/* ---- what the expressions do ----------------------------------------------------------------- */

static void smile_raises_both_mouth_corners_by_over_2_mm(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    pose(&f, "smile", 1.0f);
    assert_above(delta(&f, "mouth_corner_l", 1), 2 * MM);
    assert_above(delta(&f, "mouth_corner_r", 1), 2 * MM);
    /* ...and draws them outward (zygomatic major pulls up and out). */
    assert_above(delta(&f, "mouth_corner_l", 0), 0.0);
    assert_below(delta(&f, "mouth_corner_r", 0), 0.0);
    fm_test_fixture_close(&f);
}

static void frown_lowers_both_mouth_corners_by_over_2_mm(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    pose(&f, "frown", 1.0f);
    assert_below(delta(&f, "mouth_corner_l", 1), -2 * MM);
    assert_below(delta(&f, "mouth_corner_r", 1), -2 * MM);
    /* AU4, the brow lowerer, brings the inner brows down. */
    assert_below(delta(&f, "brow_inner_l", 1), -MM);
    assert_below(delta(&f, "brow_inner_r", 1), -MM);
    fm_test_fixture_close(&f);
}

static void surprise_raises_the_brows_and_drops_the_jaw(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    pose(&f, "surprise", 1.0f);
    const char *brows[] = {"brow_inner_l", "brow_inner_r", "brow_outer_l", "brow_outer_r"};
    for (size_t k = 0; k < COUNT_OF(brows); k++)
        assert_above(delta(&f, brows[k], 1), 2 * MM);
    assert_below(delta(&f, "chin", 1), -5 * MM);
    uint32_t up = fm_test_landmark(f.mesh, "lip_upper_mid");
    uint32_t low = fm_test_landmark(f.mesh, "lip_lower_mid");
    assert_below(f.pos[3 * low + 1], f.pos[3 * up + 1]);
    assert_above(f.pos[3 * up + 1] - f.pos[3 * low + 1], 5 * MM); /* the mouth stands open */
    fm_test_fixture_close(&f);
}

static void kiss_draws_the_mouth_corners_together_by_over_2_mm(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    uint32_t l = fm_test_landmark(f.mesh, "mouth_corner_l");
    uint32_t r = fm_test_landmark(f.mesh, "mouth_corner_r");
    double before = (double)f.rest[3 * l] - f.rest[3 * r];
    pose(&f, "kiss", 1.0f);
    double after = (double)f.pos[3 * l] - f.pos[3 * r];
    assert_above(after, 0.0); /* still the left corner on the left */
    assert_above(before - after, 2 * MM);
    /* The pucker pushes the lips forward. */
    assert_above(delta(&f, "lip_upper_mid", 2), MM);
    assert_above(delta(&f, "lip_lower_mid", 2), MM);
    fm_test_fixture_close(&f);
}

static void blink_closes_each_upper_lid_onto_the_lower_one_at(fm_test_fixture *f)
{
    /* AU45 = 1: the margin midpoints meet (under 10% of their rest distance, the issue's
     * bound), and so does every pair of margin vertices. The lid surface is built so that one
     * rotation lays the whole upper margin exactly onto the lower one; what is left is float
     * rounding of a ~1 cm rotation (~1e-9 m), so 1 um (1e-4 of the ~1 cm opening) also holds. */
    fm_face_reset(f->face);
    assert_int_equal(fm_face_set_action_unit(f->face, "AU45", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_evaluate(f->face, f->pos, 12), FM_OK);
    for (int side = 0; side < 2; side++) {
        uint32_t up = fm_test_landmark(f->mesh, side ? "eyelid_upper_mid_r" : "eyelid_upper_mid_l");
        uint32_t low =
            fm_test_landmark(f->mesh, side ? "eyelid_lower_mid_r" : "eyelid_lower_mid_l");
        double open = distance(f->rest, up, low), shut = distance(f->pos, up, low);
        assert_above(open, 5 * MM);
        assert_below(shut, 0.1 * open);
        uint32_t upper[64], lower[64];
        uint32_t pairs = fm_test_lid_margins(f->mesh, f->rest, side, upper, lower, 64);
        assert_true(pairs >= 3);
        for (uint32_t k = 0; k < pairs; k++) {
            double o = distance(f->rest, upper[k], lower[k]);
            double s = distance(f->pos, upper[k], lower[k]);
            if (!(s < 0.1 * o && s < STAYS))
                print_message("detail %u side %d: margin pair %u/%u %.3g m apart (rest "
                              "%.3g m)\n",
                              (unsigned)f->detail, side, (unsigned)upper[k], (unsigned)lower[k], s,
                              o);
            assert_below(s, 0.1 * o);
            assert_below(s, STAYS);
        }
        /* The lower lid does not move: the upper one came down to it. */
        for (uint32_t k = 0; k < pairs; k++)
            assert_memory_equal(f->pos + 3 * lower[k], f->rest + 3 * lower[k], 3 * sizeof(float));
    }
}

static void blink_closes_each_upper_lid_onto_the_lower_one(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS,
                              blink_closes_each_upper_lid_onto_the_lower_one_at);
}

static void closed_lids_stay_closed_whatever_the_brows_and_cheeks_do_at(fm_test_fixture *f)
{
    /* The brow and eye-ring muscles are masked off the lid margins (skin_but_lid_margins), so
     * with AU45 = 1 the margins stay shut under every brow, cheek and lid-tightening unit at
     * full value, in both modes. AU7 adds 0.25 to the lid, which clamps at 1 (still shut).
     * Tolerance as for the blink: 1 um, rounding is ~1e-9 m. */
    static const char *const others[] = {"AU1", "AU2", "AU4", "AU6", "AU7", "AU9"};
    fm_face_reset(f->face);
    assert_int_equal(fm_face_set_action_unit(f->face, "AU45", 1.0f, NULL), FM_OK);
    for (size_t k = 0; k < COUNT_OF(others); k++)
        assert_int_equal(fm_face_set_action_unit(f->face, others[k], 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_evaluate(f->face, f->pos, 12), FM_OK);
    for (int side = 0; side < 2; side++) {
        uint32_t upper[64], lower[64];
        uint32_t pairs = fm_test_lid_margins(f->mesh, f->rest, side, upper, lower, 64);
        assert_true(pairs >= 3);
        for (uint32_t k = 0; k < pairs; k++) {
            double s = distance(f->pos, upper[k], lower[k]);
            if (!(s < STAYS))
                print_message("mode %d detail %u side %d: margin pair %u/%u open by %.3g m\n",
                              (int)f->mode, (unsigned)f->detail, side, (unsigned)upper[k],
                              (unsigned)lower[k], s);
            assert_below(s, STAYS);
        }
    }
}

static void closed_lids_stay_closed_whatever_the_brows_and_cheeks_do(void **state)
{
    (void)state;
    for (int32_t mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++)
        fm_test_at_details_1_to_3(mode, FM_TEST_EXPRESSIONS,
                                  closed_lids_stay_closed_whatever_the_brows_and_cheeks_do_at);
}

static void intensity_0_gives_the_rest_pose_exactly(void **state)
{
    (void)state;
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_test_fixture f;
        fm_test_fixture_open(&f, 0, mode, FM_TEST_EXPRESSIONS);
        /* A new face is at rest. */
        assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
        assert_memory_equal(f.pos, f.rest, sizeof(float) * 3 * f.n);
        for (size_t k = 0; k < COUNT_OF(BUILTIN); k++) {
            /* Straight at 0, and back to 0 after full intensity. */
            pose(&f, BUILTIN[k], 0.0f);
            assert_memory_equal(f.pos, f.rest, sizeof(float) * 3 * f.n);
            set_expression(&f, BUILTIN[k], 1.0f);
            set_expression(&f, BUILTIN[k], 0.0f);
            assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
            assert_memory_equal(f.pos, f.rest, sizeof(float) * 3 * f.n);
        }
        fm_test_fixture_close(&f);
    }
}

static void neutral_at_full_intensity_is_the_rest_pose(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    pose(&f, "neutral", 1.0f);
    assert_memory_equal(f.pos, f.rest, sizeof(float) * 3 * f.n);
    float *act = malloc(sizeof(float) * f.muscles);
    assert_int_equal(fm_face_get_activations(f.face, act, f.muscles), FM_OK);
    for (uint32_t m = 0; m < f.muscles; m++)
        assert_float_exact(act[m], 0.0f);
    free(act);
    fm_test_fixture_close(&f);
}

static void symmetric_expressions_give_a_symmetric_face_at(fm_test_fixture *f)
{
    for (size_t k = 0; k < COUNT_OF(BUILTIN); k++) {
        if (strcmp(BUILTIN[k], "smirk") == 0)
            continue;
        const float weights[2] = {0.5f, 1.0f};
        for (int w = 0; w < 2; w++) {
            pose(f, BUILTIN[k], weights[w]);
            double e = fm_test_mirror_error(f->pos, f->pos, f->mirror, f->n);
            if (!(e < MIRROR_REL * f->height))
                print_message("detail %u: %s at %g: mirror error %.3g m\n", (unsigned)f->detail,
                              BUILTIN[k], (double)weights[w], e);
            assert_below(e, MIRROR_REL * f->height);
        }
    }
    /* Smirk is the one that is not (and the check can tell). */
    pose(f, "smirk", 1.0f);
    assert_above(fm_test_mirror_error(f->pos, f->pos, f->mirror, f->n), 2 * MM);
}

static void symmetric_expressions_give_a_symmetric_face(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS,
                              symmetric_expressions_give_a_symmetric_face_at);
}

static void smirk_moves_the_left_mouth_corner_and_not_the_right(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    pose(&f, "smirk", 1.0f);
    uint32_t l = fm_test_landmark(f.mesh, "mouth_corner_l");
    uint32_t r = fm_test_landmark(f.mesh, "mouth_corner_r");
    assert_above(fm_test_moved(&f, l), 2 * MM);
    assert_above(delta(&f, "mouth_corner_l", 1), 2 * MM); /* up: it is half a smile */
    assert_at_most(fm_test_moved(&f, r), STAYS);
    /* Nothing of the right half (rest x < 0) moves. */
    double right = 0.0;
    for (uint32_t v = 0; v < f.n; v++)
        if (f.rest[3 * v] < 0.0f)
            right = fmax(right, fm_test_moved(&f, v));
    assert_at_most(right, STAYS);
    fm_test_fixture_close(&f);
}

/* ---- blending and the mixing rule ------------------------------------------------------------ */

/* Fails unless every muscle the expression drives is a displacement muscle (not a rotation),
 * so that additive blending is linear in it. */
static void assert_drives_no_rotation(const fm_test_fixture *f, const char *expression)
{
    uint32_t i;
    assert_int_equal(fm_expressions_find(f->set, expression, &i), FM_OK);
    fm_expression_desc e = expression_at(f->set, i);
    for (uint32_t a = 0; a < e.count; a++) {
        uint32_t u;
        assert_int_equal(fm_rig_find_action_unit(f->rig, e.action_units[a], &u), FM_OK);
        fm_action_unit_desc d = unit_at(f->rig, u);
        for (uint32_t c = 0; c < d.channel_count; c++)
            assert_int_not_equal(muscle_at(f->layer, muscle(f, d.muscles[c])).kind,
                                 FM_MUSCLE_ROTATION);
    }
}

static void blending_is_linear_in_additive_mode(void **state)
{
    (void)state;
    /* Smile, frown and kiss drive only displacement muscles (checked), each linear in its
     * activation, and 0.3 A + 0.4 B saturates none (checked: every activation stays below its
     * maximum). So pos(0.3 A + 0.4 B) - rest = 0.3 (pos(A) - rest) + 0.4 (pos(B) - rest) up to
     * float rounding: three evaluations, each a rest position (|p| < 0.125 m, ulp 7.5e-9 m)
     * plus a few rounded displacements, a few ulps each; 1e-7 m is ~13 ulps, and 1/5000 of
     * the 0.5 mm that counts as a visible motion. */
    const char *pairs[2][2] = {{"smile", "frown"}, {"smile", "kiss"}};
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    float *a = malloc(sizeof(float) * 3 * f.n), *b = malloc(sizeof(float) * 3 * f.n);
    float *act = malloc(sizeof(float) * f.muscles);
    assert_non_null(a);
    assert_non_null(b);
    assert_non_null(act);
    for (int k = 0; k < 2; k++) {
        const char *ea = pairs[k][0], *eb = pairs[k][1];
        assert_drives_no_rotation(&f, ea);
        assert_drives_no_rotation(&f, eb);
        pose(&f, ea, 1.0f);
        memcpy(a, f.pos, sizeof(float) * 3 * f.n);
        pose(&f, eb, 1.0f);
        memcpy(b, f.pos, sizeof(float) * 3 * f.n);
        fm_face_reset(f.face);
        set_expression(&f, ea, 0.3f);
        set_expression(&f, eb, 0.4f);
        assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
        assert_int_equal(fm_face_get_activations(f.face, act, f.muscles), FM_OK);
        for (uint32_t m = 0; m < f.muscles; m++) {
            fm_muscle_desc md = muscle_at(f.layer, m);
            assert_in_closed_range(act[m], md.min_activation, md.max_activation);
            if (act[m] == md.max_activation)
                fail_msg("%s reaches its maximum %g: the blend saturates", md.name,
                         (double)md.max_activation);
        }
        double worst = 0.0, largest = 0.0;
        for (uint32_t i = 0; i < 3 * f.n; i++) {
            double got = (double)f.pos[i] - f.rest[i];
            double want = 0.3 * ((double)a[i] - f.rest[i]) + 0.4 * ((double)b[i] - f.rest[i]);
            worst = fmax(worst, fabs(got - want));
            largest = fmax(largest, fabs(want));
        }
        if (!(worst < 1e-7))
            print_message("%s + %s: blend off linear by %.3g m\n", ea, eb, worst);
        assert_below(worst, 1e-7);
        assert_above(largest, MM); /* the blend moved the face: the check has teeth */
    }
    free(a);
    free(b);
    free(act);
    fm_test_fixture_close(&f);
}

/* The mixing rule of the header, computed independently through the query API (in double):
 *   AU value a = own value + sum over expressions of weight * value;
 *   activation = own value + sum over AUs of a * channel weight, clamped to the range. */
static void mix(const fm_test_fixture *f, const float *expression_weights, const float *unit_values,
                const float *muscle_values, double *out)
{
    uint32_t units = unit_count(f->rig);
    double *a = calloc(units, sizeof(double));
    assert_non_null(a);
    for (uint32_t u = 0; u < units; u++)
        a[u] = unit_values ? unit_values[u] : 0.0;
    for (uint32_t e = 0; e < expression_count(f->set); e++) {
        fm_expression_desc d = expression_at(f->set, e);
        for (uint32_t k = 0; k < d.count; k++) {
            uint32_t u;
            assert_int_equal(fm_rig_find_action_unit(f->rig, d.action_units[k], &u), FM_OK);
            a[u] += (double)expression_weights[e] * d.values[k];
        }
    }
    for (uint32_t m = 0; m < f->muscles; m++)
        out[m] = muscle_values ? muscle_values[m] : 0.0;
    for (uint32_t u = 0; u < units; u++) {
        fm_action_unit_desc d = unit_at(f->rig, u);
        for (uint32_t c = 0; c < d.channel_count; c++)
            out[muscle(f, d.muscles[c])] += a[u] * d.weights[c];
    }
    for (uint32_t m = 0; m < f->muscles; m++) {
        fm_muscle_desc md = muscle_at(f->layer, m);
        out[m] = fmin(fmax(out[m], md.min_activation), md.max_activation);
    }
    free(a);
}

static void activations_follow_the_mixing_rule(void **state)
{
    (void)state;
    /* Activations are float sums of a handful of products of values <= 1.5: 1e-6 is several
     * ulps of 1.5 (1.8e-7) and far below any weight in the tables (0.15 is the smallest). */
    const double tol = 1e-6;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    float *act = malloc(sizeof(float) * f.muscles);
    double *want = malloc(sizeof(double) * f.muscles);
    assert_non_null(act);
    assert_non_null(want);

    /* By hand: smile at 0.5 (AU12 1, AU6 0.4), AU12L at 0.2, zygomatic_major_l's own 0.1.
     * AU12 = 0.5, AU6 = 0.2, AU12L = 0.2, so
     *   zygomatic_major_l = 0.1 + 0.5 * 1 + 0.2 * 0.15 + 0.2 * 1 = 0.83,
     *   zygomatic_major_r = 0.5 + 0.03 = 0.53, orbicularis_oculi_l/_r = 0.2 * 0.7 = 0.14,
     *   everything else 0. */
    set_expression(&f, "smile", 0.5f);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12L", 0.2f, NULL), FM_OK);
    assert_int_equal(fm_face_set_muscle(f.face, "zygomatic_major_l", 0.1f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, act, f.muscles), FM_OK);
    uint32_t zl = muscle(&f, "zygomatic_major_l"), zr = muscle(&f, "zygomatic_major_r");
    uint32_t ol = muscle(&f, "orbicularis_oculi_l"), orr = muscle(&f, "orbicularis_oculi_r");
    for (uint32_t m = 0; m < f.muscles; m++) {
        double expected = m == zl ? 0.83 : m == zr ? 0.53 : (m == ol || m == orr) ? 0.14 : 0.0;
        assert_float_equal(act[m], expected, tol);
    }

    /* Clamped at the top of the range (1.5 for displacement muscles, manual 9.2):
     * AU12 1 + AU12L 1 + AU6 1 * 0.15 = 2.15 on zygomatic_major_l. */
    fm_face_reset(f.face);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU12L", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU6", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, act, f.muscles), FM_OK);
    assert_float_exact(act[zl], 1.5f);
    assert_float_equal(act[zr], 1.15, tol);
    /* And at the bottom: AU5 at 1 is -0.35 on the lid, a muscle's own -0.5 takes it to the
     * lid's minimum -0.5 (manual 9.2: "down to -0.5 opens it"), not -0.85. */
    assert_int_equal(fm_face_set_action_unit(f.face, "AU5L", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_muscle(f.face, "eyelid_upper_l", -0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, act, f.muscles), FM_OK);
    assert_float_exact(act[muscle(&f, "eyelid_upper_l")], -0.5f);

    /* A busy mix, set through the bulk setters, against the rule in double. */
    uint32_t ne = expression_count(f.set), nu = unit_count(f.rig);
    float *ew = calloc(ne, sizeof(float)), *uv = calloc(nu, sizeof(float));
    float *mv = calloc(f.muscles, sizeof(float));
    assert_non_null(ew);
    assert_non_null(uv);
    assert_non_null(mv);
    for (uint32_t e = 0; e < ne; e++)
        ew[e] = (float)((e * 7) % 5) / 10.0f; /* 0 .. 0.4 */
    for (uint32_t u = 0; u < nu; u++)
        uv[u] = (float)((u * 3) % 4) / 8.0f; /* 0 .. 0.375 */
    for (uint32_t m = 0; m < f.muscles; m++)
        mv[m] = (float)(m % 3) / 10.0f; /* 0 .. 0.2, in every range */
    assert_int_equal(fm_face_set_expressions(f.face, ew, ne, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_units(f.face, uv, nu, NULL), FM_OK);
    assert_int_equal(fm_face_set_muscles(f.face, mv, f.muscles, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(f.face, act, f.muscles), FM_OK);
    mix(&f, ew, uv, mv, want);
    uint32_t clamped = 0;
    for (uint32_t m = 0; m < f.muscles; m++) {
        assert_float_equal(act[m], want[m], tol);
        clamped += want[m] == 1.5 || want[m] == 1.0;
    }
    assert_true(clamped > 0); /* the mix reaches the clamp somewhere */
    free(ew);
    free(uv);
    free(mv);
    free(act);
    free(want);
    fm_test_fixture_close(&f);
}

/* ---- expressions added at run time ----------------------------------------------------------- */

static void expression_added_after_a_face_was_created_is_usable_on_that_face(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    uint32_t before = expression_count(f.set);
    const char *units[2] = {"AU12R", "AU46R"};
    const float values[2] = {0.5f, 1.0f};
    fm_expression_desc d = fm_test_expression("wink_and_grin", units, values, 2);
    fm_error err;
    assert_int_equal(fm_expressions_add(f.set, &d, &err), FM_OK);
    assert_int_equal(expression_count(f.set), before + 1);
    /* On the face made before the add: at weight 1, the same as the AUs at those values. */
    set_expression(&f, "wink_and_grin", 1.0f);
    assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
    fm_face *direct = fm_test_face(f.rig, NULL, NULL);
    assert_int_equal(fm_face_set_action_unit(direct, "AU12R", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(direct, "AU46R", 1.0f, NULL), FM_OK);
    float *want = malloc(sizeof(float) * 3 * f.n);
    assert_non_null(want);
    assert_int_equal(fm_face_evaluate(direct, want, 12), FM_OK);
    assert_memory_equal(f.pos, want, sizeof(float) * 3 * f.n);
    assert_memory_not_equal(f.pos, f.rest, sizeof(float) * 3 * f.n);
    /* Earlier expressions keep working beside it, and the bulk setter sees it too. */
    set_expression(&f, "smile", 0.5f);
    float *w = calloc(before + 1, sizeof(float));
    assert_non_null(w);
    assert_int_equal(fm_face_set_expressions(f.face, w, before, NULL), FM_ERR_INVALID_ARG);
    w[before] = 1.0f;
    assert_int_equal(fm_face_set_expressions(f.face, w, before + 1, NULL), FM_OK);
    assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
    assert_memory_equal(f.pos, want, sizeof(float) * 3 * f.n);
    free(w);
    free(want);
    fm_face_destroy(direct);
    fm_test_fixture_close(&f);
}

static void expressions_get_returns_what_was_added(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    char name[16] = "pout", u0[8] = "AU17", u1[8] = "AU15";
    const char *units[2] = {u0, u1};
    float values[2] = {0.75f, 0.25f};
    fm_expression_desc d = fm_test_expression(name, units, values, 2);
    assert_int_equal(fm_expressions_add(f.set, &d, NULL), FM_OK);
    memset(name, 'x', sizeof name - 1); /* copied: the caller's buffers may change */
    memset(u0, 'x', sizeof u0 - 1);
    values[0] = 9.0f;
    uint32_t i;
    assert_int_equal(fm_expressions_find(f.set, "pout", &i), FM_OK);
    assert_int_equal(i, expression_count(f.set) - 1);
    fm_expression_desc got = expression_at(f.set, i);
    assert_int_equal(got.struct_size, sizeof got);
    assert_string_equal(got.name, "pout");
    assert_int_equal(got.count, 2);
    assert_string_equal(got.action_units[0], "AU17");
    assert_string_equal(got.action_units[1], "AU15");
    assert_float_exact(got.values[0], 0.75f);
    assert_float_exact(got.values[1], 0.25f);
    /* An empty expression (like neutral) is allowed. */
    fm_expression_desc empty = fm_test_expression("blank", NULL, NULL, 0);
    assert_int_equal(fm_expressions_add(f.set, &empty, NULL), FM_OK);
    fm_test_fixture_close(&f);
}

static void builtin_expressions_are_the_manual_table(void **state)
{
    (void)state;
    /* Manual 9.4, exactly: the action units and their values at intensity 1. */
    static const struct {
        const char *name;
        const char *units[8];
        float values[8];
    } table[] = {
        {"neutral", {0}, {0}},
        {"smile", {"AU12", "AU6"}, {1.0f, 0.4f}},
        {"frown", {"AU4", "AU15", "AU17"}, {0.9f, 0.8f, 0.5f}},
        {"horror",
         {"AU1", "AU4", "AU5", "AU20", "AU16", "AU27"},
         {1.0f, 0.7f, 1.0f, 1.0f, 0.6f, 0.6f}},
        {"surprise", {"AU1", "AU2", "AU5", "AU26"}, {1.0f, 1.0f, 0.8f, 1.0f}},
        {"kiss", {"AU18", "AU22"}, {1.0f, 0.25f}},
        {"happiness", {"AU6", "AU12", "AU25"}, {0.8f, 1.0f, 0.4f}},
        {"sadness", {"AU1", "AU4", "AU15", "AU17"}, {0.8f, 0.5f, 0.8f, 0.3f}},
        {"anger", {"AU4", "AU5", "AU7", "AU23", "AU24"}, {1.0f, 0.6f, 0.7f, 0.8f, 0.5f}},
        {"fear",
         {"AU1", "AU2", "AU4", "AU5", "AU7", "AU20", "AU26"},
         {1.0f, 0.6f, 0.6f, 1.0f, 0.3f, 0.8f, 0.6f}},
        {"disgust", {"AU9", "AU10", "AU15", "AU17"}, {1.0f, 0.6f, 0.5f, 0.4f}},
        {"smirk", {"AU12L", "AU14L"}, {1.0f, 0.6f}},
    };
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    assert_int_equal(expression_count(f.set), COUNT_OF(table));
    for (size_t k = 0; k < COUNT_OF(table); k++) {
        fm_expression_desc d = expression_at(f.set, (uint32_t)k);
        assert_string_equal(d.name, table[k].name);
        uint32_t n = 0;
        while (n < 8 && table[k].units[n])
            n++;
        assert_int_equal(d.count, n);
        for (uint32_t a = 0; a < n; a++) {
            assert_string_equal(d.action_units[a], table[k].units[a]);
            assert_float_exact(d.values[a], table[k].values[a]); /* the same float literals */
        }
    }
    fm_test_fixture_close(&f);
}

static void expressions_add_rejects_over_256_action_units_as_too_large(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    enum { N = 257 };
    static const char *units[N];
    static float values[N];
    for (int i = 0; i < N; i++) {
        units[i] = "AU12";
        values[i] = 0.5f;
    }
    fm_expression_desc d = fm_test_expression("crowded", units, values, N);
    fm_error err;
    assert_int_equal(fm_expressions_add(f.set, &d, &err), FM_ERR_TOO_LARGE);
    d.count = N - 1; /* at the limit the count passes and the repeat is what fails */
    assert_int_equal(fm_expressions_add(f.set, &d, &err), FM_ERR_DUPLICATE_NAME);
    assert_int_equal(expression_count(f.set), 12);
    fm_test_fixture_close(&f);
}

static void expressions_add_takes_256_distinct_action_units_and_rejects_257(void **state)
{
    (void)state;
    /* A custom rig of 300 action units on one muscle, so that 257 distinct ones exist. */
    enum { UNITS = 300, LIMIT = 256 };
    fm_mesh *mesh = fm_test_grid(2, 1.0f);
    fm_muscle_desc m;
    fm_muscle_desc_default(&m, FM_MUSCLE_LINEAR);
    m.name = "only";
    m.target[1] = 1.0f;
    fm_muscles *layer = fm_test_layer(mesh, &m, 1, FM_COMBINE_ADDITIVE);
    static char names[UNITS][8];
    static const char *unit_names[UNITS];
    static float values[UNITS];
    static fm_action_unit_desc units[UNITS];
    const char *muscles[1] = {"only"};
    const float weights[1] = {0.001f};
    for (int i = 0; i < UNITS; i++) {
        snprintf(names[i], sizeof names[i], "u%d", i);
        unit_names[i] = names[i];
        values[i] = 0.5f;
        units[i] = fm_test_action_unit(names[i], muscles, weights, 1);
    }
    fm_rig *rig = fm_test_rig(layer, units, UNITS);
    fm_expressions *set = empty_set(rig, NULL);
    fm_expression_desc d = fm_test_expression("many", unit_names, values, LIMIT + 1);
    fm_error err;
    assert_int_equal(fm_expressions_add(set, &d, &err), FM_ERR_TOO_LARGE);
    assert_int_equal(expression_count(set), 0);
    d.count = LIMIT;
    assert_int_equal(fm_expressions_add(set, &d, &err), FM_OK);
    fm_expressions_destroy(set);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void expressions_add_rejects_bad_expressions_and_leaves_the_set_unchanged(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    uint32_t count = expression_count(f.set);
    const char *one[1] = {"AU12"}, *unknown[2] = {"AU12", "AU99"},
               *twice[3] = {"AU1", "AU2", "AU1"}, *in_a_row[2] = {"AU4", "AU4"};
    const char *null_unit[1] = {NULL};
    const float ok1[1] = {0.5f}, ok2[2] = {0.5f, 0.5f}, ok3[3] = {0.5f, 0.5f, 0.5f};
    const float high[1] = {1.5f}, low[1] = {-0.1f}, nan1[1] = {NAN}, inf1[1] = {INFINITY};
    const float just_over[1] = {1.0000001f};
    struct {
        fm_expression_desc d;
        fm_result code;
        const char *names; /* what the message must mention */
    } cases[] = {
        {fm_test_expression("smile", one, ok1, 1), FM_ERR_DUPLICATE_NAME, "smile"},
        {fm_test_expression("x1", unknown, ok2, 2), FM_ERR_NOT_FOUND, "AU99"},
        {fm_test_expression("x2", one, high, 1), FM_ERR_RANGE, "AU12"},
        {fm_test_expression("x3", one, low, 1), FM_ERR_RANGE, "AU12"},
        {fm_test_expression("x4", one, just_over, 1), FM_ERR_RANGE, "AU12"},
        {fm_test_expression("x5", one, nan1, 1), FM_ERR_NOT_FINITE, "AU12"},
        {fm_test_expression("x6", one, inf1, 1), FM_ERR_NOT_FINITE, "AU12"},
        {fm_test_expression("x7", twice, ok3, 3), FM_ERR_DUPLICATE_NAME, "AU1"},
        {fm_test_expression("x7b", in_a_row, ok2, 2), FM_ERR_DUPLICATE_NAME, "AU4"},
        {fm_test_expression("", one, ok1, 1), FM_ERR_INVALID_ARG, ""},
        {fm_test_expression(NULL, one, ok1, 1), FM_ERR_INVALID_ARG, ""},
        {fm_test_expression("x8", NULL, ok1, 1), FM_ERR_INVALID_ARG, "x8"},
        {fm_test_expression("x9", one, NULL, 1), FM_ERR_INVALID_ARG, "x9"},
        {fm_test_expression("x10", null_unit, ok1, 1), FM_ERR_INVALID_ARG, "x10"},
    };
    for (size_t k = 0; k < COUNT_OF(cases); k++) {
        fm_error err;
        fm_result r = fm_expressions_add(f.set, &cases[k].d, &err);
        if (r != cases[k].code)
            print_message("case %u: got %d, expected %d (%s)\n", (unsigned)k, (int)r,
                          (int)cases[k].code, err.message);
        assert_int_equal(r, cases[k].code);
        assert_int_equal(err.code, r);
        assert_non_null(strstr(err.message, cases[k].names));
        assert_int_equal(expression_count(f.set), count);
    }
    fm_expression_desc sized = fm_test_expression("x11", one, ok1, 1);
    sized.struct_size = 3; /* under the size of struct_size itself */
    fm_error err;
    assert_int_equal(fm_expressions_add(f.set, &sized, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_add: desc->struct_size is 3"));
    assert_int_equal(fm_expressions_add(NULL, &sized, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_expressions_add(f.set, NULL, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(expression_count(f.set), count);
    /* The boundary values themselves are fine. */
    const float edges[2] = {0.0f, 1.0f};
    const char *two[2] = {"AU12", "AU15"};
    fm_expression_desc edge = fm_test_expression("edges", two, edges, 2);
    assert_int_equal(fm_expressions_add(f.set, &edge, NULL), FM_OK);
    assert_int_equal(expression_count(f.set), count + 1);
    /* The failed names did not get in. */
    uint32_t i;
    assert_int_equal(fm_expressions_find(f.set, "x1", &i), FM_ERR_NOT_FOUND);
    fm_test_fixture_close(&f);
}

static void expressions_add_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const char *units[1] = {"AU12"};
    const float values[1] = {0.5f};
    /* 0 expressions: the first add makes the list and the expression; 16: the list grows. */
    const uint32_t prefill[2] = {0, 16};
    for (int k = 0; k < 2; k++) {
        fm_test_alloc ta;
        fm_test_alloc_init(&ta, 0);
        fm_expressions *set = empty_set(rig, &ta.hooks);
        for (uint32_t i = 0; i < prefill[k]; i++) {
            char name[16];
            snprintf(name, sizeof name, "e%u", (unsigned)i);
            fm_expression_desc d = fm_test_expression(name, units, values, 1);
            assert_int_equal(fm_expressions_add(set, &d, NULL), FM_OK);
        }
        long live = ta.live_blocks;
        long long bytes = ta.live_bytes;
        fm_expression_desc d = fm_test_expression("new", units, values, 1);
        long n;
        for (n = 1;; n++) {
            ta.fail_at = ta.calls + n;
            fm_error err;
            fm_result r = fm_expressions_add(set, &d, &err);
            if (r == FM_OK)
                break;
            assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
            assert_int_equal(err.code, FM_ERR_OUT_OF_MEMORY);
            assert_int_equal(expression_count(set), prefill[k]);
            assert_int_equal(ta.live_blocks, live);
            assert_int_equal(ta.live_bytes, bytes);
            assert_true(n < 20);
        }
        assert_true(n > 1);
        ta.fail_at = 0;
        assert_int_equal(expression_count(set), prefill[k] + 1);
        uint32_t i;
        assert_int_equal(fm_expressions_find(set, "new", &i), FM_OK);
        fm_expressions_destroy(set);
        assert_int_equal(ta.live_blocks, 0);
        assert_int_equal(ta.live_bytes, 0);
    }
    fm_rig_destroy(rig);
}

/* The default expressions of the rig ctx, made with `allocator` (an fm_test_make_fn). */
static fm_result make_default_set(void *ctx, const fm_allocator *allocator, void **made,
                                  fm_error *err)
{
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.allocator = allocator;
    fm_expressions *set = *made;
    fm_result r = fm_expressions_create(ctx, &d, &set, err);
    *made = set;
    return r;
}

/* An empty set of expressions of the rig ctx, made with `allocator` (an fm_test_make_fn). */
static fm_result make_empty_set(void *ctx, const fm_allocator *allocator, void **made,
                                fm_error *err)
{
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.builtin = 0;
    d.allocator = allocator;
    fm_expressions *set = *made;
    fm_result r = fm_expressions_create(ctx, &d, &set, err);
    *made = set;
    return r;
}

static void expressions_create_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_test_alloc ta;
    fm_error err;
    void *made;
    long n = fm_test_fail_each_allocation(&ta, 100, make_default_set, rig, &made, &err);
    fm_expressions *set = made;
    assert_true(n > (long)COUNT_OF(BUILTIN)); /* a block per expression at least */
    assert_int_equal(expression_count(set), COUNT_OF(BUILTIN));
    fm_expressions_destroy(set);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
    /* fm_expressions_create alone, too (and with no fm_error to fill). */
    fm_test_fail_each_allocation(&ta, 100, make_empty_set, rig, &made, NULL);
    fm_expressions_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    set = (fm_expressions *)(uintptr_t)0x1;
    assert_int_equal(fm_expressions_create(NULL, NULL, &set, NULL), FM_ERR_INVALID_ARG);
    assert_null(set);
    fm_error err2;
    assert_int_equal(fm_expressions_create(rig, NULL, NULL, &err2), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err2.message, "fm_expressions_create"));
    fm_expressions_destroy(NULL); /* a no-op */
    fm_rig_destroy(rig);
}

static void face_set_expression_fails_cleanly_when_room_cannot_be_made(void **state)
{
    (void)state;
    /* A face meeting an expression added after it was made needs room for its weight; when
     * that allocation fails the call is OUT_OF_MEMORY and the face is as it was. */
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_face *face = fm_test_face(f.rig, f.set, &ta.hooks);
    assert_int_equal(fm_face_set_expression(face, "smile", 0.5f, NULL), FM_OK);
    const char *units[1] = {"AU4"};
    const float values[1] = {1.0f};
    fm_expression_desc d = fm_test_expression("scowl", units, values, 1);
    assert_int_equal(fm_expressions_add(f.set, &d, NULL), FM_OK);
    float *before = malloc(sizeof(float) * f.muscles), *after = malloc(sizeof(float) * f.muscles);
    assert_non_null(before);
    assert_non_null(after);
    assert_int_equal(fm_face_get_activations(face, before, f.muscles), FM_OK);
    long live = ta.live_blocks;
    ta.fail_at = ta.calls + 1;
    fm_error err;
    assert_int_equal(fm_face_set_expression(face, "scowl", 1.0f, &err), FM_ERR_OUT_OF_MEMORY);
    assert_int_equal(err.code, FM_ERR_OUT_OF_MEMORY);
    assert_int_equal(fm_face_get_activations(face, after, f.muscles), FM_OK);
    assert_memory_equal(before, after, sizeof(float) * f.muscles);
    assert_int_equal(ta.live_blocks, live);
    /* The bulk setter, likewise. */
    uint32_t ne = expression_count(f.set);
    float *w = calloc(ne, sizeof(float));
    assert_non_null(w);
    w[ne - 1] = 1.0f;
    ta.fail_at = ta.calls + 1;
    assert_int_equal(fm_face_set_expressions(face, w, ne, NULL), FM_ERR_OUT_OF_MEMORY);
    assert_int_equal(fm_face_get_activations(face, after, f.muscles), FM_OK);
    assert_memory_equal(before, after, sizeof(float) * f.muscles);
    /* Once memory is there, it works, and keeps smile at 0.5. */
    ta.fail_at = 0;
    assert_int_equal(fm_face_set_expression(face, "scowl", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(face, after, f.muscles), FM_OK);
    uint32_t z = muscle(&f, "zygomatic_major_l"), c = muscle(&f, "corrugator_l");
    assert_float_exact(after[z], before[z]);
    assert_above(after[z], 0.0f);
    assert_above(after[c], before[c]);
    fm_face_destroy(face);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
    free(w);
    free(before);
    free(after);
    fm_test_fixture_close(&f);
}

/* ---- rejected inputs change nothing ---------------------------------------------------------- */

typedef struct snapshot {
    float *act, *pos;
} snapshot;

static void take(const fm_test_fixture *f, snapshot *s)
{
    s->act = malloc(sizeof(float) * f->muscles);
    s->pos = malloc(sizeof(float) * 3 * f->n);
    assert_non_null(s->act);
    assert_non_null(s->pos);
    assert_int_equal(fm_face_get_activations(f->face, s->act, f->muscles), FM_OK);
    assert_int_equal(fm_face_evaluate(f->face, s->pos, 12), FM_OK);
}

static void assert_same(const fm_test_fixture *f, const snapshot *s, const char *what)
{
    snapshot now;
    take(f, &now);
    if (memcmp(now.act, s->act, sizeof(float) * f->muscles) != 0)
        print_message("%s changed the activations\n", what);
    assert_memory_equal(now.act, s->act, sizeof(float) * f->muscles);
    assert_memory_equal(now.pos, s->pos, sizeof(float) * 3 * f->n);
    free(now.act);
    free(now.pos);
}

static void check(const fm_test_fixture *f, const snapshot *s, fm_result got, fm_result want,
                  const fm_error *err, const char *what)
{
    if (got != want)
        print_message("%s: got %d, expected %d\n", what, (int)got, (int)want);
    assert_int_equal(got, want);
    assert_int_equal(err->code, want);
    assert_true(strlen(err->message) > 0);
    assert_same(f, s, what);
    /* A stored but not yet resolved input would show only at the next resolve: force one by
     * setting mentalis's own value to what it already is (0.2, see the set-up). */
    assert_int_equal(fm_face_set_muscle(f->face, "mentalis", 0.2f, NULL), FM_OK);
    assert_same(f, s, what);
}

static void rejected_inputs_leave_the_face_unchanged(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    /* A face that is not at rest, so that "unchanged" is not the same as "reset". */
    set_expression(&f, "smile", 0.6f);
    set_expression(&f, "surprise", 0.3f);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU4R", 0.4f, NULL), FM_OK);
    assert_int_equal(fm_face_set_muscle(f.face, "mentalis", 0.2f, NULL), FM_OK);
    snapshot s;
    take(&f, &s);
    assert_memory_not_equal(s.pos, f.rest, sizeof(float) * 3 * f.n);
    fm_error err;
#define CHECK(call, code) check(&f, &s, (call), (code), &err, #call)
    CHECK(fm_face_set_expression(f.face, "grin", 0.5f, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "grin"));
    CHECK(fm_face_set_expression(f.face, "smile", 1.5f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_expression(f.face, "smile", -0.1f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_expression(f.face, "smile", NAN, &err), FM_ERR_NOT_FINITE);
    CHECK(fm_face_set_expression(f.face, "smile", INFINITY, &err), FM_ERR_NOT_FINITE);
    CHECK(fm_face_set_expression(f.face, NULL, 0.5f, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_action_unit(f.face, "AU99", 0.5f, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "AU99"));
    CHECK(fm_face_set_action_unit(f.face, "AU12", 1.5f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_action_unit(f.face, "AU12", -0.1f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_action_unit(f.face, "AU12", NAN, &err), FM_ERR_NOT_FINITE);
    CHECK(fm_face_set_action_unit(f.face, "AU4R", -INFINITY, &err), FM_ERR_NOT_FINITE);
    CHECK(fm_face_set_muscle(f.face, "platysma", 0.5f, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "platysma"));
    CHECK(fm_face_set_muscle(f.face, "zygomatic_major_l", 1.6f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_muscle(f.face, "zygomatic_major_l", -0.1f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_muscle(f.face, "eyelid_upper_l", -0.6f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_muscle(f.face, "eyelid_upper_l", 1.1f, &err), FM_ERR_RANGE);
    CHECK(fm_face_set_muscle(f.face, "mentalis", NAN, &err), FM_ERR_NOT_FINITE);
    /* The bulk setters: a wrong count, or one bad value (last, so the good ones come first),
     * change nothing. */
    uint32_t ne = expression_count(f.set), nu = unit_count(f.rig);
    uint32_t most = ne > nu ? ne : nu;
    most = most > f.muscles ? most : f.muscles;
    float *v = malloc(sizeof(float) * (most + 1));
    assert_non_null(v);
    for (uint32_t i = 0; i <= most; i++)
        v[i] = 0.25f;
    CHECK(fm_face_set_expressions(f.face, v, ne - 1, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_expressions(f.face, v, ne + 1, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_expressions(f.face, NULL, ne, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_action_units(f.face, v, nu - 1, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_action_units(f.face, v, 0, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_action_units(f.face, NULL, nu, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_muscles(f.face, v, f.muscles + 1, &err), FM_ERR_INVALID_ARG);
    CHECK(fm_face_set_muscles(f.face, NULL, f.muscles, &err), FM_ERR_INVALID_ARG);
    const float bad[3] = {1.5f, -0.1f, NAN};
    const fm_result codes[3] = {FM_ERR_RANGE, FM_ERR_RANGE, FM_ERR_NOT_FINITE};
    for (int k = 0; k < 3; k++) {
        v[ne - 1] = bad[k];
        CHECK(fm_face_set_expressions(f.face, v, ne, &err), codes[k]);
        v[ne - 1] = 0.25f;
        v[nu - 1] = bad[k];
        CHECK(fm_face_set_action_units(f.face, v, nu, &err), codes[k]);
        v[nu - 1] = 0.25f;
    }
    /* Muscles: 2.0 is above every maximum (1.5), -1.1 below every minimum (-1, the gaze). */
    const float bad_m[3] = {2.0f, -1.1f, NAN};
    for (int k = 0; k < 3; k++) {
        v[f.muscles - 1] = bad_m[k];
        CHECK(fm_face_set_muscles(f.face, v, f.muscles, &err), codes[k]);
        v[f.muscles - 1] = 0.25f;
    }
#undef CHECK
    /* The same calls with good values do change the face (the checks above could fail). */
    assert_int_equal(fm_face_set_action_units(f.face, v, nu, NULL), FM_OK);
    snapshot changed;
    take(&f, &changed);
    assert_memory_not_equal(changed.act, s.act, sizeof(float) * f.muscles);
    free(changed.act);
    free(changed.pos);
    /* A face without expressions knows none. */
    fm_face *bare = fm_test_face(f.rig, NULL, NULL);
    assert_int_equal(fm_face_set_expression(bare, "smile", 0.5f, &err), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_face_set_expressions(bare, NULL, 0, NULL), FM_OK); /* 0 of 0 */
    fm_face_destroy(bare);
    free(v);
    free(s.act);
    free(s.pos);
    fm_test_fixture_close(&f);
}

/* ---- API 0.2: initial expressions, truncated and larger descriptors, small info structs ----- */

/* fm_expression_desc as an older header might have declared it: a name and a count, no arrays. */
typedef struct older_expression_desc {
    uint32_t struct_size;
    uint32_t count;
    const char *name;
} older_expression_desc;

/* Descriptors followed by a field this library does not know (a newer header's). */
typedef struct newer_expression_desc {
    fm_expression_desc d;
    uint64_t later;
} newer_expression_desc;
typedef struct newer_expressions_desc {
    fm_expressions_desc d;
    uint64_t later;
} newer_expressions_desc;

static void initial_expressions_follow_the_builtin_ones_or_stand_alone(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    const char *u0[2] = {"AU12R", "AU46R"}, *u1[1] = {"AU4"};
    const float v0[2] = {0.5f, 1.0f}, v1[1] = {0.25f};
    fm_expression_desc given[2] = {fm_test_expression("wink_and_grin", u0, v0, 2),
                                   fm_test_expression("scowl", u1, v1, 1)};
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.expressions = given;
    d.expression_count = 2;
    for (uint32_t builtin = 0; builtin <= 1; builtin++) {
        d.builtin = builtin;
        fm_error err;
        fm_result r;
        fm_expressions *set = try_create(rig, &d, &r, &err);
        assert_int_equal(r, FM_OK);
        uint32_t first = builtin ? (uint32_t)COUNT_OF(BUILTIN) : 0;
        assert_int_equal(expression_count(set), first + 2);
        if (builtin)
            assert_string_equal(expression_at(set, 0).name, "neutral");
        fm_expression_desc e = expression_at(set, first);
        assert_string_equal(e.name, "wink_and_grin");
        assert_int_equal(e.count, 2);
        assert_string_equal(e.action_units[1], "AU46R");
        assert_float_exact(e.values[0], 0.5f);
        e = expression_at(set, first + 1);
        assert_string_equal(e.name, "scowl");
        assert_int_equal(e.count, 1);
        assert_float_exact(e.values[0], 0.25f);
        uint32_t i;
        assert_int_equal(fm_expressions_find(set, "scowl", &i), FM_OK);
        assert_int_equal(i, first + 1);
        fm_expressions_destroy(set);
    }
    fm_rig_destroy(rig);
}

static void a_bad_initial_expression_fails_the_create_naming_it(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    const char *good[1] = {"AU4"}, *unknown[1] = {"AU99"};
    const float v[1] = {0.5f};
    fm_expression_desc given[2] = {fm_test_expression("scowl", good, v, 1),
                                   fm_test_expression("odd", unknown, v, 1)};
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.expressions = given;
    d.expression_count = 2;
    d.allocator = &ta.hooks;
    fm_error err;
    fm_result r;
    assert_null(try_create(rig, &d, &r, &err));
    assert_int_equal(r, FM_ERR_NOT_FOUND);
    assert_string_equal(err.message, "fm_expressions_create: desc->expressions[1] 'odd': the rig "
                                     "has no action unit 'AU99'");
    assert_int_equal(ta.live_blocks, 0); /* the built-in ones and "scowl" were freed */
    /* A name the built-in set already has. */
    given[1] = fm_test_expression("smile", good, v, 1);
    assert_null(try_create(rig, &d, &r, &err));
    assert_int_equal(r, FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "fm_expressions_create: desc->expressions[1] 'smile'"));
    /* ...which is fine without the built-in set. */
    d.builtin = 0;
    fm_expressions *set = try_create(rig, &d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(expression_count(set), 2);
    fm_expressions_destroy(set);
    /* Two of one name among the given ones. */
    given[1] = fm_test_expression("scowl", good, v, 1);
    assert_null(try_create(rig, &d, &r, &err));
    assert_int_equal(r, FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "desc->expressions[1] 'scowl'"));
    /* A count without an array. */
    d.expressions = NULL;
    assert_null(try_create(rig, &d, &r, &err));
    assert_int_equal(r, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_create: desc->expressions is NULL"));
    assert_int_equal(ta.live_blocks, 0);
    fm_rig_destroy(rig);
}

/* The set of the descriptor ctx, made with `allocator` (an fm_test_make_fn). */
static fm_result make_set_of(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    const void *const *args = ctx; /* rig, desc */
    fm_expressions_desc d = *(const fm_expressions_desc *)args[1];
    d.allocator = allocator;
    fm_expressions *set = *made;
    fm_result r = fm_expressions_create(args[0], &d, &set, err);
    *made = set;
    return r;
}

static void create_with_initial_expressions_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    const char *u[1] = {"AU4"};
    const float v[1] = {0.5f};
    fm_expression_desc given[2] = {fm_test_expression("a", u, v, 1),
                                   fm_test_expression("b", u, v, 1)};
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.expressions = given;
    d.expression_count = 2;
    const void *args[2] = {rig, &d};
    fm_test_alloc ta;
    fm_error err;
    void *made;
    long n = fm_test_fail_each_allocation(&ta, 100, make_set_of, args, &made, &err);
    assert_true(n > (long)COUNT_OF(BUILTIN) + 2); /* a block per expression at least */
    assert_int_equal(expression_count(made), COUNT_OF(BUILTIN) + 2);
    fm_expressions_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    fm_rig_destroy(rig);
}

static void expressions_desc_truncated_before_a_field_leaves_it_at_its_default(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 1); /* fails at once if it is ever used */
    const char *u[1] = {"AU4"};
    const float v[1] = {0.5f};
    fm_expression_desc given[1] = {fm_test_expression("scowl", u, v, 1)};
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.builtin = 0;
    d.expressions = given;
    d.expression_count = 1;
    d.allocator = &ta.hooks;
    fm_error err;
    fm_result r;
    /* Without the allocator field: malloc, and the given expression is there. */
    d.struct_size = offsetof(fm_expressions_desc, allocator);
    fm_expressions *set = try_create(rig, &d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(expression_count(set), 1);
    assert_int_equal(ta.calls, 0);
    fm_expressions_destroy(set);
    /* Without the expressions: an empty set (builtin 0 was read). */
    d.struct_size = offsetof(fm_expressions_desc, expressions);
    set = try_create(rig, &d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(expression_count(set), 0);
    fm_expressions_destroy(set);
    /* Only struct_size: builtin, which it does not reach, keeps its default 1. */
    d.struct_size = sizeof d.struct_size;
    set = try_create(rig, &d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(expression_count(set), COUNT_OF(BUILTIN));
    fm_expressions_destroy(set);
    assert_int_equal(ta.calls, 0);
    /* Under 4 bytes is no size. */
    d.struct_size = 0;
    assert_null(try_create(rig, &d, &r, &err));
    assert_int_equal(r, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_create: desc->struct_size is 0"));
    fm_rig_destroy(rig);
}

static void expressions_of_a_smaller_struct_size_have_no_action_units(void **state)
{
    (void)state;
    /* Elements that end before the arrays: read at their own stride, their arrays NULL, so
     * with count 0 they are expressions with no action units (like neutral). */
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    older_expression_desc old[2] = {{sizeof old[0], 0, "first"}, {sizeof old[0], 0, "second"}};
    assert_int_equal(sizeof old[0], offsetof(fm_expression_desc, action_units));
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.builtin = 0;
    d.expressions = (const fm_expression_desc *)(const void *)old;
    d.expression_count = 2;
    fm_error err;
    fm_result r;
    fm_expressions *set = try_create(rig, &d, &r, &err);
    if (r != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(expression_count(set), 2);
    assert_string_equal(expression_at(set, 0).name, "first");
    assert_string_equal(expression_at(set, 1).name, "second");
    assert_int_equal(expression_at(set, 1).count, 0);
    /* fm_expressions_add reads a truncated descriptor the same way; a count whose arrays lie
     * past the size has none to read. */
    older_expression_desc one = {sizeof one, 0, "third"};
    assert_int_equal(fm_expressions_add(set, (const fm_expression_desc *)(const void *)&one, &err),
                     FM_OK);
    assert_int_equal(expression_at(set, 2).count, 0);
    older_expression_desc counted = {sizeof counted, 1, "fourth"};
    assert_int_equal(
        fm_expressions_add(set, (const fm_expression_desc *)(const void *)&counted, &err),
        FM_ERR_INVALID_ARG);
    assert_int_equal(expression_count(set), 3);
    fm_expressions_destroy(set);
    fm_rig_destroy(rig);
}

static void
larger_expression_descs_are_read_when_their_tail_is_zero_and_rejected_otherwise(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    const char *u[1] = {"AU4"};
    const float v[1] = {0.5f};
    newer_expression_desc given[2];
    memset(given, 0, sizeof given);
    given[0].d = fm_test_expression("a", u, v, 1);
    given[1].d = fm_test_expression("b", u, v, 1);
    given[0].d.struct_size = given[1].d.struct_size = sizeof given[0];
    newer_expressions_desc big;
    memset(&big, 0, sizeof big);
    fm_expressions_desc_default(&big.d);
    big.d.struct_size = sizeof big;
    big.d.builtin = 0;
    big.d.expressions = &given[0].d;
    big.d.expression_count = 2;
    fm_error err;
    fm_result r;
    fm_expressions *set = try_create(rig, &big.d, &r, &err);
    assert_int_equal(r, FM_OK);
    assert_int_equal(expression_count(set), 2);
    assert_string_equal(expression_at(set, 1).name, "b");
    assert_int_equal(expression_at(set, 1).count, 1);
    /* fm_expressions_add too. */
    newer_expression_desc extra;
    memset(&extra, 0, sizeof extra);
    extra.d = fm_test_expression("c", u, v, 1);
    extra.d.struct_size = sizeof extra;
    assert_int_equal(fm_expressions_add(set, &extra.d, &err), FM_OK);
    extra.d.name = "d";
    extra.later = 1;
    assert_int_equal(fm_expressions_add(set, &extra.d, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_add: desc sets byte"));
    assert_int_equal(expression_count(set), 3);
    fm_expressions_destroy(set);
    /* A set byte past what the library knows, in the set's desc or in an element. */
    given[1].later = 1;
    assert_null(try_create(rig, &big.d, &r, &err));
    assert_int_equal(r, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_create: desc->expressions[1] sets byte"));
    given[1].later = 0;
    big.later = 1;
    assert_null(try_create(rig, &big.d, &r, &err));
    assert_int_equal(r, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_expressions_create: desc sets byte"));
    fm_rig_destroy(rig);
}

static void expressions_info_and_get_write_no_byte_past_their_struct_size(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_expressions *set = empty_set(rig, NULL);
    const char *u[2] = {"AU4", "AU15"};
    const float v[2] = {0.5f, 0.25f};
    fm_expression_desc d = fm_test_expression("scowl", u, v, 2);
    assert_int_equal(fm_expressions_add(set, &d, NULL), FM_OK);
    unsigned char untouched[64];
    memset(untouched, 0xab, sizeof untouched);

    fm_expressions_info info;
    memset(&info, 0xab, sizeof info);
    const size_t info_size = offsetof(fm_expressions_info, rig);
    info.struct_size = info_size;
    assert_int_equal(fm_expressions_get_info(set, &info), FM_OK);
    assert_int_equal(info.struct_size, info_size);
    assert_int_equal(info.expression_count, 1);
    assert_memory_equal((unsigned char *)&info + info_size, untouched, sizeof info - info_size);
    info.struct_size = 2;
    assert_int_equal(fm_expressions_get_info(set, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_expressions_get_info(set, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_expressions_get_info(NULL, &info), FM_ERR_INVALID_ARG);

    fm_expression_desc got;
    memset(&got, 0xab, sizeof got);
    const size_t got_size = offsetof(fm_expression_desc, action_units);
    got.struct_size = got_size;
    assert_int_equal(fm_expressions_get(set, 0, &got), FM_OK);
    assert_int_equal(got.struct_size, got_size);
    assert_string_equal(got.name, "scowl");
    assert_memory_equal((unsigned char *)&got + got_size, untouched, sizeof got - got_size);
    /* The whole descriptor, every field. */
    got = expression_at(set, 0);
    assert_int_equal(got.struct_size, sizeof got);
    assert_int_equal(got.count, 2);
    assert_string_equal(got.action_units[1], "AU15");
    assert_float_exact(got.values[1], 0.25f);
    got.struct_size = 0;
    assert_int_equal(fm_expressions_get(set, 0, &got), FM_ERR_INVALID_ARG);
    fm_expressions_destroy(set);
    fm_rig_destroy(rig);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(builtin_expressions_exist),
        cmocka_unit_test(builtin_set_on_a_custom_rig_names_every_missing_unit_at_once),
        cmocka_unit_test(builtin_0_gives_an_empty_set_on_any_rig),
        cmocka_unit_test(null_desc_gives_the_builtin_set_as_the_default_desc_does),
        cmocka_unit_test(smile_raises_both_mouth_corners_by_over_2_mm),
        cmocka_unit_test(frown_lowers_both_mouth_corners_by_over_2_mm),
        cmocka_unit_test(surprise_raises_the_brows_and_drops_the_jaw),
        cmocka_unit_test(kiss_draws_the_mouth_corners_together_by_over_2_mm),
        cmocka_unit_test(blink_closes_each_upper_lid_onto_the_lower_one),
        cmocka_unit_test(closed_lids_stay_closed_whatever_the_brows_and_cheeks_do),
        cmocka_unit_test(intensity_0_gives_the_rest_pose_exactly),
        cmocka_unit_test(neutral_at_full_intensity_is_the_rest_pose),
        cmocka_unit_test(symmetric_expressions_give_a_symmetric_face),
        cmocka_unit_test(smirk_moves_the_left_mouth_corner_and_not_the_right),
        cmocka_unit_test(blending_is_linear_in_additive_mode),
        cmocka_unit_test(activations_follow_the_mixing_rule),
        cmocka_unit_test(expression_added_after_a_face_was_created_is_usable_on_that_face),
        cmocka_unit_test(expressions_get_returns_what_was_added),
        cmocka_unit_test(builtin_expressions_are_the_manual_table),
        cmocka_unit_test(expressions_add_rejects_over_256_action_units_as_too_large),
        cmocka_unit_test(expressions_add_takes_256_distinct_action_units_and_rejects_257),
        cmocka_unit_test(expressions_add_rejects_bad_expressions_and_leaves_the_set_unchanged),
        cmocka_unit_test(expressions_add_fails_cleanly_when_allocation_fails),
        cmocka_unit_test(expressions_create_fails_cleanly_when_allocation_fails),
        cmocka_unit_test(face_set_expression_fails_cleanly_when_room_cannot_be_made),
        cmocka_unit_test(rejected_inputs_leave_the_face_unchanged),
        cmocka_unit_test(initial_expressions_follow_the_builtin_ones_or_stand_alone),
        cmocka_unit_test(a_bad_initial_expression_fails_the_create_naming_it),
        cmocka_unit_test(create_with_initial_expressions_fails_cleanly_when_allocation_fails),
        cmocka_unit_test(expressions_desc_truncated_before_a_field_leaves_it_at_its_default),
        cmocka_unit_test(expressions_of_a_smaller_struct_size_have_no_action_units),
        cmocka_unit_test(
            larger_expression_descs_are_read_when_their_tail_is_zero_and_rejected_otherwise),
        cmocka_unit_test(expressions_info_and_get_write_no_byte_past_their_struct_size),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
