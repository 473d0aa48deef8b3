/* ARKit's 52 blend shapes both ways: the table (lib/rig/arkit.c), what each shape does on the
 * default rig, a face's ARKit input and its mixing rule (lib/face/face.c), and ARKit frames on
 * tracks (lib/speech/track.c). Live Link Face files are test_live_link.c's. */
/* fm_track_forget_before is experimental. */
#define FM_EXPERIMENTAL

#include "fm_test.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Apple's names in Apple's order, typed from ARFaceAnchor.BlendShapeLocation's documentation
 * (grouped as there: eyes, jaw, mouth, brows, cheeks, nose, tongue). */
static const char *const APPLE[52] = {
    "eyeBlinkLeft",      "eyeLookDownLeft",    "eyeLookInLeft",
    "eyeLookOutLeft",    "eyeLookUpLeft",      "eyeSquintLeft",
    "eyeWideLeft",       "eyeBlinkRight",      "eyeLookDownRight",
    "eyeLookInRight",    "eyeLookOutRight",    "eyeLookUpRight",
    "eyeSquintRight",    "eyeWideRight",       "jawForward",
    "jawLeft",           "jawRight",           "jawOpen",
    "mouthClose",        "mouthFunnel",        "mouthPucker",
    "mouthLeft",         "mouthRight",         "mouthSmileLeft",
    "mouthSmileRight",   "mouthFrownLeft",     "mouthFrownRight",
    "mouthDimpleLeft",   "mouthDimpleRight",   "mouthStretchLeft",
    "mouthStretchRight", "mouthRollLower",     "mouthRollUpper",
    "mouthShrugLower",   "mouthShrugUpper",    "mouthPressLeft",
    "mouthPressRight",   "mouthLowerDownLeft", "mouthLowerDownRight",
    "mouthUpperUpLeft",  "mouthUpperUpRight",  "browDownLeft",
    "browDownRight",     "browInnerUp",        "browOuterUpLeft",
    "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",
    "cheekSquintRight",  "noseSneerLeft",      "noseSneerRight",
    "tongueOut"};

/* The shapes docs/manual.md ("ARKit") lists as moving nothing on the default rig: no jaw
 * thrust or sideways jaw, no sideways lips, no lip suck, no cheek puff. */
static const char *const NOT_ON_DEFAULT_RIG[] = {
    "jawForward",     "jawLeft",        "jawRight",        "mouthLeft", "mouthRight",
    "mouthRollLower", "mouthRollUpper", "mouthShrugUpper", "cheekPuff"};

static int listed(const char *name, const char *const *list, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (strcmp(list[i], name) == 0)
            return 1;
    return 0;
}

static fm_arkit_shape shape_at(uint32_t i)
{
    fm_arkit_shape s = {.struct_size = sizeof s};
    assert_int_equal(fm_arkit_get_shape(i, &s), FM_OK);
    return s;
}

static void table_has_apples_52_names_in_apples_order(void **state)
{
    (void)state;
    assert_int_equal(FM_ARKIT_SHAPE_COUNT, 52);
    for (uint32_t i = 0; i < 52; i++)
        assert_string_equal(shape_at(i).name, APPLE[i]);
}

static void find_shape_takes_apples_names_and_live_links_capitalised_ones(void **state)
{
    (void)state;
    for (uint32_t i = 0; i < 52; i++) {
        uint32_t at = 99;
        assert_int_equal(fm_arkit_find_shape(APPLE[i], &at), FM_OK);
        assert_int_equal(at, i);
        char upper[40];
        snprintf(upper, sizeof upper, "%s", APPLE[i]);
        upper[0] = (char)(upper[0] - 'a' + 'A');
        at = 99;
        assert_int_equal(fm_arkit_find_shape(upper, &at), FM_OK);
        assert_int_equal(at, i);
    }
    uint32_t at;
    assert_int_equal(fm_arkit_find_shape("eyeblinkleft", &at), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_arkit_find_shape("EYEBLINKLEFT", &at), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_arkit_find_shape("", &at), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_arkit_find_shape("HeadYaw", &at), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_arkit_find_shape(NULL, &at), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_arkit_find_shape("jawOpen", NULL), FM_ERR_INVALID_ARG);
}

static void get_shape_checks_its_arguments(void **state)
{
    (void)state;
    fm_arkit_shape s = {.struct_size = sizeof s};
    assert_int_equal(fm_arkit_get_shape(0, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_arkit_get_shape(52, &s), FM_ERR_INDEX_RANGE);
    s.struct_size = 0;
    assert_int_equal(fm_arkit_get_shape(0, &s), FM_ERR_INVALID_ARG);
    /* A shorter struct gets only what fits (struct_size, term_count). */
    fm_arkit_shape part;
    memset(&part, 0xab, sizeof part);
    part.struct_size = 8;
    assert_int_equal(fm_arkit_get_shape(0, &part), FM_OK);
    assert_int_equal(part.term_count, 1);
    unsigned char tail[sizeof part - 8];
    memset(tail, 0xab, sizeof tail);
    assert_memory_equal((unsigned char *)&part + 8, tail, sizeof tail);
}

/* A term names a unit as fm_rig_find_action_unit takes it: "AU<number>" with an optional L or
 * R; values are in (0, 1]. On the default rig every term resolves but the documented ones. */
static void every_term_is_an_action_unit_name_the_default_rig_has_or_is_documented(void **state)
{
    (void)state;
    fm_rig *rig;
    assert_int_equal(fm_rig_create_default(NULL, &rig, NULL), FM_OK);
    static const char *const LACKED[] = {"AU28", "AU29", "AU30L", "AU30R", "AU34"};
    for (uint32_t i = 0; i < 52; i++) {
        fm_arkit_shape s = shape_at(i);
        assert_true(s.term_count <= 2);
        uint32_t found = 0;
        for (uint32_t k = 0; k < s.term_count; k++) {
            const char *u = s.terms[k].action_unit;
            unsigned number = 0;
            char side = 0, rest = 0;
            int n = sscanf(u, "AU%u%c%c", &number, &side, &rest);
            assert_true(n == 1 || (n == 2 && (side == 'L' || side == 'R')));
            assert_true(s.terms[k].value > 0.0f && s.terms[k].value <= 1.0f);
            uint32_t index;
            if (fm_rig_find_action_unit(rig, u, &index) == FM_OK)
                found++;
            else if (!listed(u, LACKED, COUNT_OF(LACKED)))
                fail_msg("%s: the default rig has no %s and the manual does not say so", s.name, u);
        }
        int lacking = listed(s.name, NOT_ON_DEFAULT_RIG, COUNT_OF(NOT_ON_DEFAULT_RIG));
        if (lacking != (found == 0))
            fail_msg("%s: %u of its terms are on the default rig, the manual says %s", s.name,
                     (unsigned)found, lacking ? "none" : "some");
    }
    fm_rig_destroy(rig);
}

/* ---- on the built-in face ------------------------------------------------------------------ */

typedef struct scene {
    fm_face *face;
    const fm_mesh *mesh;
    uint32_t n;
    float *rest, *pos;
    double eye; /* the distance between the eye centres */
} scene;

static void scene_open(scene *s)
{
    assert_int_equal(fm_face_create(NULL, &s->face, NULL), FM_OK);
    fm_face_info fi = fm_test_face_info(s->face);
    s->mesh = fi.mesh;
    s->n = fi.vertex_count;
    s->rest = fm_test_positions(s->mesh);
    s->pos = malloc((size_t)s->n * 3 * sizeof(float));
    assert_non_null(s->pos);
    s->eye = fm_test_distance(s->rest, fm_test_landmark(s->mesh, "eye_centre_l"),
                              fm_test_landmark(s->mesh, "eye_centre_r"));
}

static void scene_close(scene *s)
{
    free(s->rest);
    free(s->pos);
    fm_face_destroy(s->face);
}

/* The face with shape i at weight w (the others 0), evaluated into s->pos. */
static void pose(scene *s, uint32_t i, float w)
{
    float weights[52] = {0};
    weights[i] = w;
    fm_error err;
    assert_int_equal(fm_face_set_arkit(s->face, weights, 52, &err), FM_OK);
    assert_int_equal(fm_face_evaluate(s->face, s->pos, 12), FM_OK);
}

static uint32_t index_of(const char *name)
{
    uint32_t i;
    assert_int_equal(fm_arkit_find_shape(name, &i), FM_OK);
    return i;
}

static double largest_move(const scene *s)
{
    double most = 0.0;
    for (uint32_t v = 0; v < s->n; v++) {
        double d = 0.0;
        for (int k = 0; k < 3; k++)
            d += pow(s->pos[3 * v + k] - s->rest[3 * v + k], 2);
        most = sqrt(d) > most ? sqrt(d) : most;
    }
    return most;
}

/* The largest upper-to-lower margin gap of one eye (side 0 left, 1 right) in s->pos. */
static double lid_gap(const scene *s, int side)
{
    uint32_t upper[64], lower[64];
    uint32_t m = fm_test_lid_margins(s->mesh, s->rest, side, upper, lower, 64);
    assert_true(m > 0);
    double most = 0.0;
    for (uint32_t k = 0; k < m; k++) {
        double d = 0.0;
        for (int c = 0; c < 3; c++)
            d += pow(s->pos[3 * upper[k] + c] - s->pos[3 * lower[k] + c], 2);
        most = sqrt(d) > most ? sqrt(d) : most;
    }
    return most;
}

static void eye_blink_left_closes_the_left_lid_and_not_the_right(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    pose(&s, index_of("eyeBlinkLeft"), 0.0f);
    double open_l = lid_gap(&s, 0), open_r = lid_gap(&s, 1);
    assert_above(open_l, 0.05 * s.eye); /* open at rest */
    pose(&s, index_of("eyeBlinkLeft"), 1.0f);
    /* Closed: the margins meet to float rounding of the rotation (1e-5 eye distances). */
    assert_below(lid_gap(&s, 0), 1e-5 * s.eye);
    assert_near(lid_gap(&s, 1), open_r, 1e-7);
    pose(&s, index_of("eyeBlinkRight"), 1.0f);
    assert_below(lid_gap(&s, 1), 1e-5 * s.eye);
    assert_near(lid_gap(&s, 0), open_l, 1e-7);
    scene_close(&s);
}

static void mouth_smile_left_raises_the_left_corner_only(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    uint32_t l = fm_test_landmark(s.mesh, "mouth_corner_l");
    uint32_t r = fm_test_landmark(s.mesh, "mouth_corner_r");
    pose(&s, index_of("mouthSmileLeft"), 1.0f);
    /* Up and out (+x is the subject's left) by a visible amount, 5% of the eye distance. */
    assert_above(s.pos[3 * l + 1] - s.rest[3 * l + 1], 0.05 * s.eye);
    assert_above(s.pos[3 * l + 0] - s.rest[3 * l + 0], 0.0);
    /* The other corner is outside the left muscles' reach: it stays within a micrometre. */
    for (int k = 0; k < 3; k++)
        assert_near(s.pos[3 * r + k], s.rest[3 * r + k], 1e-6);
    scene_close(&s);
}

static void jaw_open_lowers_the_chin_and_parts_the_lips(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    uint32_t chin = fm_test_landmark(s.mesh, "chin");
    uint32_t top = fm_test_landmark(s.mesh, "lip_upper_mid");
    uint32_t bottom = fm_test_landmark(s.mesh, "lip_lower_mid");
    uint32_t brow = fm_test_landmark(s.mesh, "brow_inner_l");
    pose(&s, index_of("jawOpen"), 1.0f);
    /* AU27 is the rig's whole jaw rotation, 0.38 rad: the chin drops by a good part of an eye
     * distance (a fifth at least), the lips part, and the brows do not move. */
    assert_below(s.pos[3 * chin + 1] - s.rest[3 * chin + 1], -0.2 * s.eye);
    assert_above(fm_test_distance(s.pos, top, bottom), 0.2 * s.eye);
    for (int k = 0; k < 3; k++)
        assert_float_exact(s.pos[3 * brow + k], s.rest[3 * brow + k]);
    scene_close(&s);
}

/* Each Left shape and its Right are mirror images: the default rig's paired muscles are placed
 * for the left and mirrored, on a mirror-symmetric mesh, so only float rounding differs
 * (within 1e-5 eye distances). */
static void mirrored_pairs_are_mirror_images(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    uint32_t *map = fm_test_mirror_map(s.mesh, s.rest);
    float *left = malloc((size_t)s.n * 3 * sizeof(float));
    assert_non_null(left);
    uint32_t pairs = 0;
    for (uint32_t i = 0; i < 52; i++) {
        const char *name = APPLE[i];
        size_t n = strlen(name);
        if (n < 4 || strcmp(name + n - 4, "Left") != 0)
            continue;
        char right[40];
        snprintf(right, sizeof right, "%.*sRight", (int)(n - 4), name);
        pose(&s, i, 1.0f);
        memcpy(left, s.pos, (size_t)s.n * 3 * sizeof(float));
        pose(&s, index_of(right), 1.0f);
        double e = fm_test_mirror_error(left, s.pos, map, s.n);
        if (e > 1e-5 * s.eye)
            fail_msg("%s and %s differ from mirror images by %g m", name, right, e);
        pairs++;
    }
    assert_int_equal(pairs, 20); /* every Left shape, the empty jawLeft and mouthLeft too */
    free(left);
    free(map);
    scene_close(&s);
}

static void every_shape_moves_the_face_unless_the_rig_lacks_its_units(void **state)
{
    (void)state;
    scene s;
    scene_open(&s);
    for (uint32_t i = 0; i < 52; i++) {
        pose(&s, i, 1.0f);
        double moved = largest_move(&s);
        if (listed(APPLE[i], NOT_ON_DEFAULT_RIG, COUNT_OF(NOT_ON_DEFAULT_RIG))) {
            if (moved != 0.0)
                fail_msg("%s moved the default face by %g m", APPLE[i], moved);
        } else if (moved < 0.01 * s.eye) {
            fail_msg("%s moved the default face by only %g m", APPLE[i], moved);
        }
    }
    scene_close(&s);
}

/* ---- the face's ARKit input ---------------------------------------------------------------- */

/* The mixing rule: ARKit weights add (weight * term value) to each term's unit, like an
 * expression, so setting them equals setting those AU values by hand. Weights up to 0.5 keep
 * every summed unit within [0, 1] for fm_face_set_action_units (the most shared, AU24, gets
 * 1 + 0.5 + 0.5 times the weights of mouthClose and the presses). Equal to float rounding. */
static void arkit_weights_equal_setting_the_action_units_by_hand(void **state)
{
    (void)state;
    fm_face *a, *b;
    assert_int_equal(fm_face_create(NULL, &a, NULL), FM_OK);
    assert_int_equal(fm_face_create(NULL, &b, NULL), FM_OK);
    fm_face_info fi = fm_test_face_info(a);
    float weights[52];
    uint32_t seed = 12;
    for (uint32_t i = 0; i < 52; i++)
        weights[i] = (float)(0.5 * fm_test_random(&seed));
    float *units = calloc(fi.action_unit_count, sizeof(float));
    float *ma = calloc(fi.muscle_count, sizeof(float)),
          *mb = calloc(fi.muscle_count, sizeof(float));
    assert_non_null(units);
    assert_non_null(ma);
    assert_non_null(mb);
    for (uint32_t i = 0; i < 52; i++) {
        fm_arkit_shape sh = shape_at(i);
        for (uint32_t k = 0; k < sh.term_count; k++) {
            uint32_t u;
            if (fm_rig_find_action_unit(fi.rig, sh.terms[k].action_unit, &u) == FM_OK)
                units[u] += weights[i] * sh.terms[k].value;
        }
    }
    fm_error err;
    assert_int_equal(fm_face_set_arkit(a, weights, 52, &err), FM_OK);
    assert_int_equal(fm_face_set_action_units(b, units, fi.action_unit_count, &err), FM_OK);
    assert_int_equal(fm_face_get_activations(a, ma, fi.muscle_count), FM_OK);
    assert_int_equal(fm_face_get_activations(b, mb, fi.muscle_count), FM_OK);
    for (uint32_t m = 0; m < fi.muscle_count; m++)
        assert_near(ma[m], mb[m], 1e-6);
    /* And it adds to the other inputs: smile on both, ARKit on one, units on the other. */
    assert_int_equal(fm_face_set_expression(a, "smile", 0.5f, &err), FM_OK);
    assert_int_equal(fm_face_set_expression(b, "smile", 0.5f, &err), FM_OK);
    assert_int_equal(fm_face_get_activations(a, ma, fi.muscle_count), FM_OK);
    assert_int_equal(fm_face_get_activations(b, mb, fi.muscle_count), FM_OK);
    for (uint32_t m = 0; m < fi.muscle_count; m++)
        assert_near(ma[m], mb[m], 1e-6);
    /* fm_face_reset clears the ARKit input with the others. */
    fm_face_reset(a);
    assert_int_equal(fm_face_get_activations(a, ma, fi.muscle_count), FM_OK);
    for (uint32_t m = 0; m < fi.muscle_count; m++)
        assert_float_exact(ma[m], 0.0);
    free(units);
    free(ma);
    free(mb);
    fm_face_destroy(a);
    fm_face_destroy(b);
}

static void bad_arkit_input_leaves_the_face_unchanged(void **state)
{
    (void)state;
    fm_face *face;
    assert_int_equal(fm_face_create(NULL, &face, NULL), FM_OK);
    fm_face_info fi = fm_test_face_info(face);
    float good[52] = {0};
    good[index_of("jawOpen")] = 0.4f;
    fm_error err;
    assert_int_equal(fm_face_set_arkit(face, good, 52, &err), FM_OK);
    float *before = calloc(fi.muscle_count, sizeof(float));
    float *after = calloc(fi.muscle_count, sizeof(float));
    assert_non_null(before);
    assert_non_null(after);
    assert_int_equal(fm_face_get_activations(face, before, fi.muscle_count), FM_OK);
    float bad[52] = {0};
    bad[0] = 1.0f;
    bad[7] = NAN;
    assert_int_equal(fm_face_set_arkit(face, bad, 52, &err), FM_ERR_NOT_FINITE);
    assert_string_equal(err.message, "fm_face_set_arkit: weights[7] (eyeBlinkRight) is not finite");
    bad[7] = 1.5f;
    assert_int_equal(fm_face_set_arkit(face, bad, 52, &err), FM_ERR_RANGE);
    assert_string_equal(
        err.message, "fm_face_set_arkit: weights[7] (eyeBlinkRight) must be in [0, 1] (got 1.5)");
    bad[7] = -0.25f;
    assert_int_equal(fm_face_set_arkit(face, bad, 52, &err), FM_ERR_RANGE);
    assert_int_equal(fm_face_set_arkit(face, good, 51, &err), FM_ERR_INVALID_ARG);
    assert_string_equal(err.message, "fm_face_set_arkit: count is 51, ARKit has 52 shapes");
    assert_int_equal(fm_face_set_arkit(face, NULL, 52, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_set_arkit(NULL, good, 52, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_get_activations(face, after, fi.muscle_count), FM_OK);
    assert_memory_equal(before, after, fi.muscle_count * sizeof(float));
    free(before);
    free(after);
    fm_face_destroy(face);
}

/* ---- ARKit frames on tracks ---------------------------------------------------------------- */

typedef fm_test_face_track frames;

/* A frame whose every weight is w, but shape `one`'s, which is 1 - w. */
static void frame_of(float w, uint32_t one, float out[52])
{
    for (uint32_t i = 0; i < 52; i++)
        out[i] = i == one ? 1.0f - w : w;
}

static void frames_interpolate_linearly_and_hold_at_the_ends(void **state)
{
    (void)state;
    frames f;
    fm_test_face_track_open(&f, NULL);
    float a[52], b[52], c[52], got[52];
    frame_of(0.2f, 3, a);
    frame_of(0.6f, 3, b);
    frame_of(0.0f, 3, c);
    fm_error err;
    assert_int_equal(fm_track_evaluate_arkit(f.track, 0.0, got, 52), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 1.0, a, 52, &err), FM_OK);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 2.0, b, 52, &err), FM_OK);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 4.0, c, 52, &err), FM_OK);
    fm_track_info info = fm_test_track_info(f.track);
    assert_int_equal(info.arkit_frame_count, 3);
    assert_float_exact(info.end_time, 4.0);
    /* By hand: at 1.25 a quarter of the way from a to b; at 3 half way from b to c. */
    static const double times[] = {-5.0, 1.0, 1.25, 2.0, 3.0, 4.0, 100.0};
    static const double want[] = {0.2, 0.2, 0.3, 0.6, 0.3, 0.0, 0.0};
    for (size_t k = 0; k < COUNT_OF(times); k++) {
        assert_int_equal(fm_track_evaluate_arkit(f.track, times[k], got, 52), FM_OK);
        assert_near(got[0], want[k], 1e-6);
        assert_near(got[3], 1.0 - want[k], 1e-6);
    }
    assert_int_equal(fm_track_evaluate_arkit(f.track, NAN, got, 52), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_track_evaluate_arkit(f.track, 0.0, got, 51), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_evaluate_arkit(f.track, 0.0, NULL, 52), FM_ERR_INVALID_ARG);
    /* fm_face_set_track sets the face's ARKit input from them, as fm_face_set_arkit would. */
    fm_face *g;
    assert_int_equal(fm_face_create(NULL, &g, NULL), FM_OK);
    fm_face_info fi = fm_test_face_info(f.face);
    assert_int_equal(fm_face_set_track(f.face, f.track, 1.25, &err), FM_OK);
    assert_int_equal(fm_track_evaluate_arkit(f.track, 1.25, got, 52), FM_OK);
    assert_int_equal(fm_face_set_arkit(g, got, 52, &err), FM_OK);
    float *ma = calloc(fi.muscle_count, sizeof(float)),
          *mb = calloc(fi.muscle_count, sizeof(float));
    assert_non_null(ma);
    assert_non_null(mb);
    assert_int_equal(fm_face_get_activations(f.face, ma, fi.muscle_count), FM_OK);
    assert_int_equal(fm_face_get_activations(g, mb, fi.muscle_count), FM_OK);
    assert_memory_equal(ma, mb, fi.muscle_count * sizeof(float));
    free(ma);
    free(mb);
    fm_face_destroy(g);
    fm_test_face_track_close(&f);
}

static void bad_frames_are_refused_and_leave_the_track_unchanged(void **state)
{
    (void)state;
    frames f;
    fm_test_face_track_open(&f, NULL);
    float w[52] = {0};
    fm_error err;
    assert_int_equal(fm_track_add_arkit_frame(f.track, 1.0, w, 52, &err), FM_OK);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 1.0, w, 52, &err), FM_ERR_RANGE);
    assert_string_equal(err.message, "fm_track_add_arkit_frame: the frame at 1 s is not after the "
                                     "previous frame (1 s)");
    assert_int_equal(fm_track_add_arkit_frame(f.track, 0.5, w, 52, &err), FM_ERR_RANGE);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 2e9, w, 52, &err), FM_ERR_RANGE);
    assert_int_equal(fm_track_add_arkit_frame(f.track, INFINITY, w, 52, &err), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 2.0, w, 53, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_add_arkit_frame(f.track, 2.0, NULL, 52, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_add_arkit_frame(NULL, 2.0, w, 52, &err), FM_ERR_INVALID_ARG);
    w[51] = 1.0001f;
    assert_int_equal(fm_track_add_arkit_frame(f.track, 2.0, w, 52, &err), FM_ERR_RANGE);
    assert_string_equal(err.message, "fm_track_add_arkit_frame: weights[51] (tongueOut) must be in "
                                     "[0, 1] (got 1.0001)");
    w[51] = NAN;
    assert_int_equal(fm_track_add_arkit_frame(f.track, 2.0, w, 52, &err), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_test_track_info(f.track).arkit_frame_count, 1);
    /* fm_track_clear starts a new time line: an earlier frame is fine again. */
    fm_track_clear(f.track);
    assert_int_equal(fm_test_track_info(f.track).arkit_frame_count, 0);
    w[51] = 0.0f;
    assert_int_equal(fm_track_add_arkit_frame(f.track, 0.5, w, 52, &err), FM_OK);
    fm_test_face_track_close(&f);
}

static void forget_before_keeps_the_frame_it_interpolates_from(void **state)
{
    (void)state;
    frames f;
    fm_test_face_track_open(&f, NULL);
    float w[52] = {0}, got[52], kept[52];
    for (int k = 0; k < 10; k++) {
        w[0] = (float)k / 10.0f;
        assert_int_equal(fm_track_add_arkit_frame(f.track, k, w, 52, NULL), FM_OK);
    }
    assert_int_equal(fm_track_evaluate_arkit(f.track, 6.5, kept, 52), FM_OK);
    assert_int_equal(fm_track_forget_before(f.track, 6.5), FM_OK);
    /* Frames 6 to 9 stay: 6 is the last at or before 6.5. */
    assert_int_equal(fm_test_track_info(f.track).arkit_frame_count, 4);
    assert_int_equal(fm_track_evaluate_arkit(f.track, 6.5, got, 52), FM_OK);
    assert_memory_equal(got, kept, sizeof got);
    /* Past the last frame, the last one is kept and held. */
    assert_int_equal(fm_track_forget_before(f.track, 50.0), FM_OK);
    assert_int_equal(fm_test_track_info(f.track).arkit_frame_count, 1);
    assert_int_equal(fm_track_evaluate_arkit(f.track, 60.0, got, 52), FM_OK);
    assert_near(got[0], 0.9, 1e-6);
    /* And the time order still holds against it. */
    assert_int_equal(fm_track_add_arkit_frame(f.track, 9.0, w, 52, NULL), FM_ERR_RANGE);
    fm_test_face_track_close(&f);
}

/* Growth through an allocator that fails: every failure point, both modes. A failed add leaves
 * the frames as they were and leaks nothing. */
static void frame_growth_fails_cleanly(void **state)
{
    (void)state;
    for (int mode = 0; mode <= 1; mode++)
        for (long at = 1; at < 12; at++) {
            fm_test_alloc ta;
            fm_test_alloc_init_mode(&ta, 0, mode);
            frames f;
            fm_test_face_track_open(&f, &ta.hooks);
            ta.fail_at = ta.calls + at;
            float w[52] = {0};
            uint32_t added = 0;
            for (int k = 0; k < 100; k++) {
                w[1] = (float)k / 100.0f;
                fm_error err;
                fm_result r = fm_track_add_arkit_frame(f.track, k, w, 52, &err);
                if (r == FM_OK) {
                    added++;
                    continue;
                }
                assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
                assert_int_equal(fm_test_track_info(f.track).arkit_frame_count, added);
                if (added) {
                    float got[52];
                    assert_int_equal(fm_track_evaluate_arkit(f.track, 1e6, got, 52), FM_OK);
                    assert_near(got[1], (added - 1) / 100.0, 1e-6);
                }
                if (mode == FM_TEST_FAIL_FROM)
                    break;
            }
            fm_test_face_track_close(&f);
            assert_int_equal(ta.live_blocks, 0);
        }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(table_has_apples_52_names_in_apples_order),
        cmocka_unit_test(find_shape_takes_apples_names_and_live_links_capitalised_ones),
        cmocka_unit_test(get_shape_checks_its_arguments),
        cmocka_unit_test(every_term_is_an_action_unit_name_the_default_rig_has_or_is_documented),
        cmocka_unit_test(eye_blink_left_closes_the_left_lid_and_not_the_right),
        cmocka_unit_test(mouth_smile_left_raises_the_left_corner_only),
        cmocka_unit_test(jaw_open_lowers_the_chin_and_parts_the_lips),
        cmocka_unit_test(mirrored_pairs_are_mirror_images),
        cmocka_unit_test(every_shape_moves_the_face_unless_the_rig_lacks_its_units),
        cmocka_unit_test(arkit_weights_equal_setting_the_action_units_by_hand),
        cmocka_unit_test(bad_arkit_input_leaves_the_face_unchanged),
        cmocka_unit_test(frames_interpolate_linearly_and_hold_at_the_ends),
        cmocka_unit_test(bad_frames_are_refused_and_leave_the_track_unchanged),
        cmocka_unit_test(forget_before_keeps_the_frame_it_interpolates_from),
        cmocka_unit_test(frame_growth_fails_cleanly),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
