/* Rigs from landmarks (lib/rig/landmark_rig.c, face_frame.c, default_rig.c): the default rig is
 * the built-in face rigged from its own landmarks; a face moved, turned and scaled gives the
 * moved, turned and scaled rig (every action unit within 1e-4 of the eye distance); the report;
 * the MediaPipe face rigged with one call smiles, opens its jaw and closes its lids; Keith
 * Waters' face, whose lids one rotation cannot close, closes them with the lid correctives; bad
 * landmarks and arguments fail cleanly, leaking nothing. */
#define FM_EXPERIMENTAL

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "fm_test.h"

/* ---- helpers ------------------------------------------------------------------------------- */

/* The random transforms' generator (fm_test_random). */
static uint32_t rng_state = 2024u;

static fm_rig_report report_of(const fm_rig *rig)
{
    fm_rig_report r;
    memset(&r, 0, sizeof r);
    r.struct_size = sizeof r;
    assert_int_equal(fm_rig_get_report(rig, &r), FM_OK);
    return r;
}

/* The positions of the rig under the built-in expression "smile" at 1 (malloc'd). */
static float *smile_of(const fm_rig *rig)
{
    fm_expressions *set = NULL;
    fm_error err;
    if (fm_expressions_create(rig, NULL, &set, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_face *face = fm_test_face(rig, set, NULL);
    assert_int_equal(fm_face_set_expression(face, "smile", 1.0f, &err), FM_OK);
    float *p = fm_test_evaluate(face);
    fm_face_destroy(face);
    fm_expressions_destroy(set);
    return p;
}

static int has_muscle(const fm_rig *rig, const char *name)
{
    uint32_t m;
    return fm_muscles_find(fm_test_rig_info(rig).muscles, name, &m) == FM_OK;
}

static double eye_distance(const fm_mesh *mesh)
{
    float *rest = fm_test_positions(mesh);
    double d = fm_test_distance(rest, fm_test_landmark(mesh, "eye_centre_l"),
                                fm_test_landmark(mesh, "eye_centre_r"));
    free(rest);
    return d;
}

/* ---- the default rig is the built-in face rigged from its landmarks ----------------------- */

static void the_default_rig_is_the_builtin_face_rigged_from_its_landmarks(void **state)
{
    (void)state;
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_rig *def = fm_test_default_rig(detail, FM_COMBINE_ADDITIVE);
        fm_mesh *face = fm_test_builtin_face(detail);
        fm_rig *own = fm_test_landmark_rig(face, NULL);
        fm_mesh_destroy(face); /* the rig keeps a copy */
        fm_rig_info a = fm_test_rig_info(def), b = fm_test_rig_info(own);
        assert_int_equal(a.muscle_count, b.muscle_count);
        assert_int_equal(a.action_unit_count, b.action_unit_count);
        assert_int_equal(a.action_unit_count, 70);
        /* Its lips touch at rest: no lip seal. */
        assert_int_equal(a.muscle_count, 33);
        assert_false(has_muscle(own, "lip_seal_upper"));
        assert_false(has_muscle(own, "lip_seal_lower"));
        for (uint32_t u = 0; u < a.action_unit_count; u++) {
            fm_action_unit_desc ud;
            fm_action_unit_desc_default(&ud);
            assert_int_equal(fm_rig_get_action_unit(def, u, &ud), FM_OK);
            float *pa = fm_test_pose(def, ud.name, 1.0f), *pb = fm_test_pose(own, ud.name, 1.0f);
            assert_memory_equal(pa, pb, 12 * (size_t)a.vertex_count);
            free(pa);
            free(pb);
        }
        /* Its frame is the built-in face's own axes, its scale the eye distance. */
        fm_rig_report r = report_of(def);
        assert_near(r.left[0], 1.0, 1e-6);
        assert_near(r.up[1], 1.0, 1e-6);
        assert_near(r.forward[2], 1.0, 1e-6);
        assert_near(r.origin[0], 0.0, 1e-6);
        assert_true(r.scale > 0.05f && r.scale < 0.08f);
        assert_int_equal(r.warning_count, 0);
        assert_near(r.lid_closed_gap[0], 0.0, 0.02);
        assert_near(r.lid_closed_gap[1], 0.0, 0.02);
        assert_non_null(strstr(r.text, "frame: "));
        assert_null(strstr(r.text, "lips apart"));
        print_message("detail %u: scale %.5f m, lids closed to %.2f%% / %.2f%%, %u groups "
                      "inferred\n",
                      (unsigned)detail, (double)r.scale, 100.0 * r.lid_closed_gap[0],
                      100.0 * r.lid_closed_gap[1], (unsigned)r.groups_inferred);
        fm_rig_destroy(own);
        fm_rig_destroy(def);
    }
}

static void a_rig_made_otherwise_reports_nothing(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(4, 1.0f);
    fm_muscles *layer = fm_test_layer(mesh, NULL, 0, FM_COMBINE_ADDITIVE);
    fm_rig *rig = fm_test_rig(layer, NULL, 0);
    fm_rig_report r = report_of(rig);
    assert_int_equal(r.warning_count, 0);
    assert_float_exact(r.scale, 0.0);
    assert_string_equal(r.text, "");
    assert_int_equal(fm_rig_get_report(NULL, &r), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_get_report(rig, NULL), FM_ERR_INVALID_ARG);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

/* ---- equivariance -------------------------------------------------------------------------- */

/* Every action unit at 1 on the face under m against the original's frame under m. */
static double largest_error(const fm_rig *original, const fm_rig *moved,
                            const fm_test_similarity *m, double unit)
{
    fm_rig_info info = fm_test_rig_info(original);
    double worst = 0.0;
    for (uint32_t u = 0; u < info.action_unit_count; u++) {
        fm_action_unit_desc ud;
        fm_action_unit_desc_default(&ud);
        assert_int_equal(fm_rig_get_action_unit(original, u, &ud), FM_OK);
        float *a = fm_test_pose(original, ud.name, 1.0f), *b = fm_test_pose(moved, ud.name, 1.0f);
        for (uint32_t v = 0; v < info.vertex_count; v++) {
            double want[3];
            fm_test_apply(m, a + 3 * (size_t)v, want);
            for (int i = 0; i < 3; i++) {
                double e = fabs(want[i] - b[3 * (size_t)v + i]) / unit;
                worst = e > worst ? e : worst;
            }
        }
        free(a);
        free(b);
    }
    return worst;
}

static void a_moved_turned_scaled_face_gets_the_moved_turned_scaled_rig(void **state)
{
    (void)state;
    static const double scales[] = {1e-3, 0.037, 1.0, 250.0, 1e3};
    fm_mesh *face = fm_test_builtin_face(1);
    double eyes = eye_distance(face);
    const fm_test_similarity identity = fm_test_identity();
    for (int keep = 1; keep >= 0; keep--) {
        /* With the face's painted groups, and with every group inferred. */
        fm_mesh *base = fm_test_transformed_copy(face, &identity, keep);
        fm_rig *original = fm_test_landmark_rig(base, NULL);
        double worst = 0.0;
        for (size_t k = 0; k < COUNT_OF(scales); k++) {
            fm_test_similarity m = fm_test_random_similarity(&rng_state, scales[k], 30.0, eyes);
            fm_mesh *moved = fm_test_transformed_copy(base, &m, keep);
            fm_rig *rig = fm_test_landmark_rig(moved, NULL);
            fm_rig_report r = report_of(rig);
            assert_near(r.scale / (eyes * scales[k]), 1.0, 1e-5);
            double e = largest_error(original, rig, &m, eyes * scales[k]);
            worst = e > worst ? e : worst;
            fm_rig_destroy(rig);
            fm_mesh_destroy(moved);
        }
        print_message("%s groups: every action unit within %.3g eye distances of the "
                      "transformed original (scales 1e-3 .. 1e3, turned, moved up to 30)\n",
                      keep ? "painted" : "inferred", worst);
        assert_below(worst, 1e-4);
        fm_rig_destroy(original);
        fm_mesh_destroy(base);
    }
    fm_mesh_destroy(face);
}

/* ---- the MediaPipe face -------------------------------------------------------------------- */

typedef struct mediapipe {
    fm_mesh *mesh; /* prepared */
    fm_rig *rig;
    double scale;
    uint32_t corner[2], lip_upper, lip_lower, lid_upper[2], lid_lower[2];
    double eye_height; /* up coordinate of the eye line, frame units */
    fm_rig_report report;
} mediapipe;

static int mediapipe_open(mediapipe *mp)
{
    memset(mp, 0, sizeof *mp);
    if (!fm_test_have_facedata())
        return 0;
    fm_mesh *raw = fm_test_mediapipe(0);
    fm_mesh_prepare_info pi;
    mp->mesh = fm_test_prepare_mediapipe(raw, 0, &pi);
    fm_mesh_destroy(raw);
    mp->rig = fm_test_landmark_rig(mp->mesh, NULL); /* the prepared mesh carries the landmarks */
    mp->report = report_of(mp->rig);
    mp->scale = mp->report.scale;
    mp->corner[0] = fm_test_landmark(mp->mesh, "mouth_corner_l");
    mp->corner[1] = fm_test_landmark(mp->mesh, "mouth_corner_r");
    mp->lip_upper = fm_test_landmark(mp->mesh, "lip_upper_mid");
    mp->lip_lower = fm_test_landmark(mp->mesh, "lip_lower_mid");
    mp->lid_upper[0] = fm_test_landmark(mp->mesh, "eyelid_upper_mid_l");
    mp->lid_upper[1] = fm_test_landmark(mp->mesh, "eyelid_upper_mid_r");
    mp->lid_lower[0] = fm_test_landmark(mp->mesh, "eyelid_lower_mid_l");
    mp->lid_lower[1] = fm_test_landmark(mp->mesh, "eyelid_lower_mid_r");
    print_message("MediaPipe: prepared (%u mouth, %u + %u eye polygons removed), rigged: %u "
                  "warnings\n%s",
                  (unsigned)pi.mouth_polygons_removed, (unsigned)pi.eye_polygons_removed[0],
                  (unsigned)pi.eye_polygons_removed[1], (unsigned)mp->report.warning_count,
                  mp->report.text);
    return 1;
}

static void mediapipe_close(mediapipe *mp)
{
    fm_rig_destroy(mp->rig);
    fm_mesh_destroy(mp->mesh);
}

/* The component of b - a along the frame axis `axis` (0 left, 1 up, 2 forward), over scale. */
static double along(const mediapipe *mp, const float *a, const float *b, int axis)
{
    const float *dir = axis == 0 ? mp->report.left : axis == 1 ? mp->report.up : mp->report.forward;
    double s = 0.0;
    for (int i = 0; i < 3; i++)
        s += ((double)b[i] - a[i]) * dir[i];
    return s / mp->scale;
}

static void the_mediapipe_face_smiles_opens_and_blinks(void **state)
{
    (void)state;
    mediapipe mp;
    if (!mediapipe_open(&mp)) {
        print_message("skipped: no reference face data\n");
        skip();
    }
    float *rest = fm_test_pose(mp.rig, NULL, 0.0f), *smile = smile_of(mp.rig);
    fm_rig_info info = fm_test_rig_info(mp.rig);
    for (int s = 0; s < 2; s++) {
        const float *a = rest + 3 * (size_t)mp.corner[s], *b = smile + 3 * (size_t)mp.corner[s];
        double up = along(&mp, a, b, 1), out = along(&mp, a, b, 0) * (s ? -1.0 : 1.0);
        print_message("smile: mouth corner %s up %.3f, out %.3f eye distances\n", s ? "r" : "l",
                      up, out);
        assert_above(up, 0.04);
        assert_above(out, 0.0);
    }
    float *open = fm_test_pose(mp.rig, "AU26", 1.0f);
    double opened = fm_test_distance(open, mp.lip_upper, mp.lip_lower) -
                    fm_test_distance(rest, mp.lip_upper, mp.lip_lower);
    print_message("AU26: the lip mids part by %.3f eye distances more than at rest\n",
                  opened / mp.scale);
    assert_above(opened / mp.scale, 0.20);
    float *blink = fm_test_pose(mp.rig, "AU45", 1.0f);
    for (int s = 0; s < 2; s++) {
        double ratio = fm_test_distance(blink, mp.lid_upper[s], mp.lid_lower[s]) /
                       fm_test_distance(rest, mp.lid_upper[s], mp.lid_lower[s]);
        print_message("AU45: lid %s gap %.1f%% of rest\n", s ? "r" : "l", 100.0 * ratio);
        assert_below(ratio, 0.10);
    }
    /* A mouth unit moves nothing above the eyes by more than 0.5% of the eye distance. */
    static const char *const mouth_units[] = {"AU12", "AU15", "AU16", "AU20", "AU25", "AU26"};
    for (size_t k = 0; k < COUNT_OF(mouth_units); k++) {
        float *p = fm_test_pose(mp.rig, mouth_units[k], 1.0f);
        double worst = 0.0;
        for (uint32_t v = 0; v < info.vertex_count; v++) {
            double origin_up = 0.0;
            for (int i = 0; i < 3; i++)
                origin_up += ((double)rest[3 * (size_t)v + i] - mp.report.origin[i]) *
                             mp.report.up[i];
            if (origin_up / mp.scale <= 0.0)
                continue;
            double m0 = (double)p[3 * (size_t)v] - rest[3 * (size_t)v];
            double m1 = (double)p[3 * (size_t)v + 1] - rest[3 * (size_t)v + 1];
            double m2 = (double)p[3 * (size_t)v + 2] - rest[3 * (size_t)v + 2];
            double d = sqrt(m0 * m0 + m1 * m1 + m2 * m2) / mp.scale;
            worst = d > worst ? d : worst;
        }
        if (worst > 0.005)
            fail_msg("%s moves a vertex above the eyes by %.4f eye distances", mouth_units[k],
                     worst);
        free(p);
    }
    free(open);
    free(blink);
    free(smile);
    free(rest);
    mediapipe_close(&mp);
}

/* ---- lips apart at rest: the lip seal ------------------------------------------------------ */

/* The positions of the rig with the given muscles at the given values (every other input 0). */
static float *pose_muscles(const fm_rig *rig, const char *const *names, const float *values,
                           size_t count)
{
    fm_face *face = fm_test_face(rig, NULL, NULL);
    fm_error err;
    for (size_t k = 0; k < count; k++)
        if (fm_face_set_muscle(face, names[k], values[k], &err) != FM_OK)
            fail_msg("%s", err.message);
    float *out = fm_test_evaluate(face);
    fm_face_destroy(face);
    return out;
}

/* "Bob, maybe my mom bought a big pink balloon by Pam" in ARPAbet, with durations a
 * synthesizer gives at a normal rate (consonants 60-100 ms, vowels 70-150 ms): 14 bilabials,
 * among them pairs (M B) and ones before rounded and open vowels. */
typedef struct spoken {
    const char *phoneme;
    double duration;
} spoken;

static const spoken BILABIAL_SENTENCE[] = {
    {"sil", 0.20}, {"B", 0.07},  {"AA", 0.14}, {"B", 0.08},  {"M", 0.07},  {"EY", 0.13},
    {"B", 0.07},   {"IY", 0.10}, {"M", 0.07},  {"AY", 0.15}, {"M", 0.07},  {"AA", 0.14},
    {"M", 0.08},   {"B", 0.06},  {"AO", 0.15}, {"T", 0.06},  {"AH", 0.07}, {"B", 0.06},
    {"IH", 0.09},  {"G", 0.07},  {"P", 0.08},  {"IH", 0.09}, {"NG", 0.07}, {"K", 0.07},
    {"B", 0.06},   {"AH", 0.07}, {"L", 0.07},  {"UW", 0.15}, {"N", 0.08},  {"B", 0.07},
    {"AY", 0.14},  {"P", 0.09},  {"AE", 0.14}, {"M", 0.10},  {"sil", 0.30},
};

static int is_bilabial(const char *p)
{
    return !strcmp(p, "P") || !strcmp(p, "B") || !strcmp(p, "M");
}

/* The sentence spoken on the rig's face (default visemes): the widest lip-mid gap over it at
 * 100 Hz, and the largest gap at a bilabial's centre, in eye distances; *bilabials counts them. */
static void speak_bilabials(const mediapipe *mp, double *widest, double *worst, int *bilabials)
{
    fm_error err;
    fm_phonemes *ph = NULL;
    fm_track *track = NULL;
    if (fm_phonemes_create(mp->rig, NULL, &ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    if (fm_track_create(ph, NULL, &track, &err) != FM_OK)
        fail_msg("%s", err.message);
    double t = 0.0, centre[COUNT_OF(BILABIAL_SENTENCE)];
    for (size_t i = 0; i < COUNT_OF(BILABIAL_SENTENCE); i++) {
        uint32_t id;
        assert_int_equal(fm_phoneme_find(BILABIAL_SENTENCE[i].phoneme, &id, NULL, NULL), FM_OK);
        double end = t + BILABIAL_SENTENCE[i].duration;
        if (fm_track_add_phoneme(track, t, end, id, 1.0f, &err) != FM_OK)
            fail_msg("%s", err.message);
        centre[i] = 0.5 * (t + end);
        t = end;
    }
    fm_face *face = fm_test_face(mp->rig, NULL, NULL);
    fm_face_info info = fm_test_face_info(face);
    float *p = malloc(12 * (size_t)info.vertex_count);
    assert_non_null(p);
    *widest = 0.0;
    for (int step = 0; step <= (int)(t * 100.0); step++) {
        if (fm_face_set_track(face, track, 0.01 * step, &err) != FM_OK)
            fail_msg("%s", err.message);
        assert_int_equal(fm_face_evaluate(face, p, 12), FM_OK);
        double g = fm_test_distance(p, mp->lip_upper, mp->lip_lower) / mp->scale;
        *widest = g > *widest ? g : *widest;
    }
    *worst = 0.0;
    *bilabials = 0;
    for (size_t i = 0; i < COUNT_OF(BILABIAL_SENTENCE); i++) {
        if (!is_bilabial(BILABIAL_SENTENCE[i].phoneme))
            continue;
        if (fm_face_set_track(face, track, centre[i], &err) != FM_OK)
            fail_msg("%s", err.message);
        assert_int_equal(fm_face_evaluate(face, p, 12), FM_OK);
        double g = fm_test_distance(p, mp->lip_upper, mp->lip_lower) / mp->scale;
        print_message("  %-2s at %.3f s: gap %.4f eye distances\n", BILABIAL_SENTENCE[i].phoneme,
                      centre[i], g);
        *worst = g > *worst ? g : *worst;
        (*bilabials)++;
    }
    free(p);
    fm_face_destroy(face);
    fm_track_destroy(track);
    fm_phonemes_destroy(ph);
}

static void lips_apart_at_rest_close_at_every_bilabial(void **state)
{
    (void)state;
    mediapipe mp;
    if (!mediapipe_open(&mp)) {
        print_message("skipped: no reference face data\n");
        skip();
    }
    /* Apart at rest: the seal's two muscles, reported; 27 others as on the built-in face. */
    assert_above(mp.report.lip_rest_gap, 0.02);
    assert_true(has_muscle(mp.rig, "lip_seal_upper"));
    assert_true(has_muscle(mp.rig, "lip_seal_lower"));
    assert_int_equal(fm_test_rig_info(mp.rig).muscle_count, 29);
    assert_non_null(strstr(mp.report.text, "lips apart at rest"));
    float *rest = fm_test_pose(mp.rig, NULL, 0.0f);
    double rest_gap = fm_test_distance(rest, mp.lip_upper, mp.lip_lower) / mp.scale;
    /* AU24 at 0.5 (PP) and at 1, and AU23 at 1, shut the lip mids. What the seal leaves is
     * the gap's part across its pull (MediaPipe's gaps turn by 10 degrees along the mouth):
     * 6.6%, 5.5% and 7.3% of the rest gap, 0.3 to 0.5 mm on a face 63 mm between the eyes. */
    static const struct {
        const char *unit;
        float value;
    } CLOSING[] = {{"AU24", 0.5f}, {"AU24", 1.0f}, {"AU23", 1.0f}};
    for (size_t k = 0; k < COUNT_OF(CLOSING); k++) {
        float *p = fm_test_pose(mp.rig, CLOSING[k].unit, CLOSING[k].value);
        double g = fm_test_distance(p, mp.lip_upper, mp.lip_lower) / mp.scale;
        print_message("%s %.1f: lip mids %.4f eye distances apart, %.1f%% of rest (%.4f)\n",
                      CLOSING[k].unit, (double)CLOSING[k].value, g, 100.0 * g / rest_gap,
                      rest_gap);
        assert_below(g, 0.1 * rest_gap);
        free(p);
    }
    /* The seal alone moves the lips only: nothing above the nose tip, nothing beyond the
     * mouth corners along the face's left axis. */
    static const char *const SEAL[2] = {"lip_seal_upper", "lip_seal_lower"};
    static const float ONE[2] = {1.0f, 1.0f};
    float *sealed = pose_muscles(mp.rig, SEAL, ONE, 2);
    uint32_t nose = fm_test_landmark(mp.mesh, "nose_tip");
    const float *corner_l = rest + 3 * (size_t)mp.corner[0];
    const float *corner_r = rest + 3 * (size_t)mp.corner[1];
    double moved_max = 0.0;
    uint32_t moved = 0;
    double width = along(&mp, corner_r, corner_l, 0);
    for (uint32_t v = 0; v < fm_test_rig_info(mp.rig).vertex_count; v++) {
        const float *a = rest + 3 * (size_t)v, *b = sealed + 3 * (size_t)v;
        double m0 = (double)b[0] - a[0], m1 = (double)b[1] - a[1], m2 = (double)b[2] - a[2];
        double d = sqrt(m0 * m0 + m1 * m1 + m2 * m2) / mp.scale;
        if (d == 0.0)
            continue;
        moved++;
        moved_max = d > moved_max ? d : moved_max;
        assert_below(along(&mp, rest + 3 * (size_t)nose, a, 1), 0.0);
        double l = along(&mp, corner_r, a, 0);
        assert_true(l >= 0.0 && l <= width);
    }
    print_message("the seal moves %u vertices, at most %.4f eye distances (half the rest gap "
                  "%.4f)\n",
                  (unsigned)moved, moved_max, 0.5 * rest_gap);
    assert_above(moved, 20);
    assert_at_most(moved_max, 0.5 * mp.report.lip_rest_gap + 0.01);
    free(sealed);
    free(rest);
    /* Speech: every bilabial centre shut, against the widest the sentence opens. */
    double widest, worst;
    int bilabials;
    speak_bilabials(&mp, &widest, &worst, &bilabials);
    print_message("speech: %d bilabials, worst gap %.4f = %.2f%% of the widest %.4f eye "
                  "distances\n",
                  bilabials, worst, 100.0 * worst / widest, widest);
    assert_int_equal(bilabials, 14);
    assert_above(widest, 0.1);
    assert_below(worst, 0.05 * widest);
    mediapipe_close(&mp);
}

/* The seal on a moved, turned and scaled MediaPipe face: the same muscles, and every action
 * unit (the sealing ones among them) the transformed original's. */
static void the_seal_follows_a_moved_turned_scaled_face(void **state)
{
    (void)state;
    mediapipe mp;
    if (!mediapipe_open(&mp)) {
        print_message("skipped: no reference face data\n");
        skip();
    }
    static const double scales[] = {1e-2, 3.7, 400.0};
    double worst = 0.0;
    for (size_t k = 0; k < COUNT_OF(scales); k++) {
        fm_test_similarity m = fm_test_random_similarity(&rng_state, scales[k], 10.0, mp.scale);
        fm_mesh *moved = fm_test_transformed_copy(mp.mesh, &m, 0);
        fm_rig *rig = fm_test_landmark_rig(moved, NULL);
        fm_rig_report r = report_of(rig);
        assert_int_equal(fm_test_rig_info(rig).muscle_count, 29);
        assert_true(has_muscle(rig, "lip_seal_upper"));
        assert_near(r.lip_rest_gap, mp.report.lip_rest_gap, 1e-5);
        double e = largest_error(mp.rig, rig, &m, mp.scale * scales[k]);
        worst = e > worst ? e : worst;
        fm_rig_destroy(rig);
        fm_mesh_destroy(moved);
    }
    print_message("MediaPipe, sealed: every action unit within %.3g eye distances of the "
                  "transformed original\n",
                  worst);
    assert_below(worst, 1e-4);
    mediapipe_close(&mp);
}

/* ---- Waters' face: lids one rotation cannot close ------------------------------------------ */

/* Keith Waters' geoface face (FM_FACEDATA_DIR/waters), with its landmarks (+x is the
 * subject's left). Its upper lid margins lie nearer the eye than the lower ones: one rotation
 * about any axis along l leaves 36% of the rest gap, so each lid gets its corrective. */
static const fm_landmark_desc WATERS_LANDMARKS[] = {
    {"mouth_corner_l", 18},      {"mouth_corner_r", 17},      {"lip_upper_mid", 175},
    {"lip_lower_mid", 0},        {"nose_tip", 224},           {"chin", 31},
    {"eye_inner_l", 455},        {"eye_inner_r", 452},        {"eye_outer_l", 467},
    {"eye_outer_r", 466},        {"eyelid_upper_mid_l", 461}, {"eyelid_upper_mid_r", 460},
    {"eyelid_lower_mid_l", 473}, {"eyelid_lower_mid_r", 472},
};

static fm_mesh *waters_open(void)
{
    if (!fm_test_have_facedata())
        return NULL;
    fm_mesh *mesh = NULL;
    fm_error err;
    if (fm_waters_load_face(fm_test_facedata(0, "waters/faceline.dat"),
                            fm_test_facedata(1, "waters/index.dat"), NULL, &mesh,
                            &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 478);
    return mesh;
}

static fm_rig *waters_rig(const fm_mesh *mesh, int32_t mode)
{
    fm_landmark_rig_desc d;
    fm_landmark_rig_desc_default(&d);
    d.landmarks = WATERS_LANDMARKS;
    d.landmark_count = COUNT_OF(WATERS_LANDMARKS);
    d.mode = mode;
    return fm_test_landmark_rig(mesh, &d);
}

/* Waters' lid margins, corner to corner through the mid: [eye][upper, lower] (the mesh's
 * shortest edge paths; each consecutive pair is checked to be an edge). */
typedef struct margin {
    uint32_t v[8], count;
} margin;

static const margin WATERS_MARGINS[2][2] = {
    {{{455, 454, 457, 459, 461, 463, 465, 467}, 8}, {{455, 477, 475, 473, 471, 469, 467}, 7}},
    {{{452, 453, 456, 458, 460, 462, 464, 466}, 8}, {{452, 476, 474, 472, 470, 468, 466}, 7}},
};

static int is_edge(const fm_mesh *mesh, uint32_t a, uint32_t b)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    for (uint32_t p = 0; p < info.polygon_count; p++) {
        uint32_t first = info.polygon_first[p], k = info.polygon_first[p + 1] - first;
        for (uint32_t i = 0; i < k; i++) {
            uint32_t x = info.indices[first + i], y = info.indices[first + (i + 1) % k];
            if ((x == a && y == b) || (x == b && y == a))
                return 1;
        }
    }
    return 0;
}

/* The distance from point p to the polyline of margin m, in positions pos. */
static double to_margin(const float *pos, const float p[3], const margin *m)
{
    double best = HUGE_VAL;
    for (uint32_t j = 0; j + 1 < m->count; j++) {
        const float *a = pos + 3 * (size_t)m->v[j], *b = pos + 3 * (size_t)m->v[j + 1];
        double ab[3], ap[3], aa = 0.0, t = 0.0, d = 0.0;
        for (int i = 0; i < 3; i++) {
            ab[i] = (double)b[i] - a[i];
            ap[i] = (double)p[i] - a[i];
            aa += ab[i] * ab[i];
            t += ab[i] * ap[i];
        }
        t = aa > 0.0 ? t / aa : 0.0;
        t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
        for (int i = 0; i < 3; i++)
            d += (ap[i] - t * ab[i]) * (ap[i] - t * ab[i]);
        best = sqrt(d) < best ? sqrt(d) : best;
    }
    return best;
}

/* Eye s's lid in pose p: the widest gap between an upper margin vertex and the lower margin
 * over the widest at rest, and the same at the upper mid over its rest gap. */
typedef struct lid_gap {
    double worst, mid;
} lid_gap;

static lid_gap lid_closure(const fm_mesh *mesh, const float *rest, const float *p, int s)
{
    const margin *up = &WATERS_MARGINS[s][0], *low = &WATERS_MARGINS[s][1];
    for (int k = 0; k < 2; k++)
        for (uint32_t j = 0; j + 1 < WATERS_MARGINS[s][k].count; j++)
            assert_true(is_edge(mesh, WATERS_MARGINS[s][k].v[j], WATERS_MARGINS[s][k].v[j + 1]));
    assert_int_equal(up->v[0], WATERS_LANDMARKS[6 + s].vertex); /* eye_inner */
    assert_int_equal(up->v[up->count - 1], WATERS_LANDMARKS[8 + s].vertex); /* eye_outer */
    uint32_t um = WATERS_LANDMARKS[10 + s].vertex;
    double widest = 0.0, worst = 0.0;
    for (uint32_t i = 1; i + 1 < up->count; i++) {
        const float *r = rest + 3 * (size_t)up->v[i], *q = p + 3 * (size_t)up->v[i];
        double at_rest = to_margin(rest, r, low), closed = to_margin(p, q, low);
        widest = at_rest > widest ? at_rest : widest;
        worst = closed > worst ? closed : worst;
    }
    lid_gap g = {worst / widest, to_margin(p, p + 3 * (size_t)um, low) /
                                     to_margin(rest, rest + 3 * (size_t)um, low)};
    return g;
}

static void waters_face_closes_its_lids_smiles_and_opens(void **state)
{
    (void)state;
    fm_mesh *mesh = waters_open();
    if (!mesh) {
        print_message("skipped: no reference face data\n");
        skip();
    }
    static const char *const MODES[2] = {"additive", "sequential"};
    for (int mode = 0; mode < 2; mode++) {
        fm_rig *rig = waters_rig(mesh, mode ? FM_COMBINE_SEQUENTIAL : FM_COMBINE_ADDITIVE);
        fm_rig_report r = report_of(rig);
        for (const char *line = r.text; mode == 0 && *line; line += strcspn(line, "\n") + 1) {
            int len = (int)strcspn(line, "\n");
            if (strstr(line, "lid") && (const char *)strstr(line, "lid") < line + len)
                print_message("Waters' report: %.*s\n", len, line);
            if (!line[len])
                break;
        }
        /* The correctives are there and reported; nothing is left to warn about the lids. */
        assert_true(has_muscle(rig, "eyelid_fit_l"));
        assert_true(has_muscle(rig, "eyelid_fit_r"));
        assert_non_null(strstr(r.text, "corrective muscle eyelid_fit_l"));
        assert_non_null(strstr(r.text, "corrective muscle eyelid_fit_r"));
        for (const char *w = strstr(r.text, "warning: "); w; w = strstr(w + 1, "warning: ")) {
            size_t len = strcspn(w, "\n");
            char line[512];
            snprintf(line, sizeof line, "%.*s", (int)len, w);
            if (strstr(line, "lid") || strstr(line, "eye"))
                fail_msg("a warning about the lids is left: %s", line);
        }
        float *rest = fm_test_pose(rig, NULL, 0.0f);
        const fm_mesh *rigged = fm_test_rig_info(rig).mesh;
        /* AU45 lays every upper margin vertex on the lower margin; AU45 0.5 half way. */
        float *blink = fm_test_pose(rig, "AU45", 1.0f), *half = fm_test_pose(rig, "AU45", 0.5f);
        for (int s = 0; s < 2; s++) {
            lid_gap closed = lid_closure(rigged, rest, blink, s);
            lid_gap middle = lid_closure(rigged, rest, half, s);
            print_message("%s: AU45 lid %s: widest margin gap %.2f%%, at the mid %.2f%% of "
                          "rest (AU45 0.5: %.1f%%, %.1f%%); report %.2f%%\n",
                          MODES[mode], s ? "r" : "l", 100.0 * closed.worst, 100.0 * closed.mid,
                          100.0 * middle.worst, 100.0 * middle.mid,
                          100.0 * r.lid_closed_gap[s]);
            assert_below(closed.worst, 0.10);
            assert_below(closed.mid, 0.10);
            assert_below(r.lid_closed_gap[s], 0.10);
            assert_true(middle.mid > 0.2 && middle.mid < 0.8);
        }
        /* The lid raiser turns the lid alone: the corrective never acts below 0. */
        static const char *const LIDS[2] = {"eyelid_upper_l", "eyelid_upper_r"};
        static const float RAISED[2] = {-0.35f, -0.35f};
        float *raise = fm_test_pose(rig, "AU5", 1.0f), *turned = pose_muscles(rig, LIDS, RAISED, 2);
        size_t bytes = 12 * (size_t)fm_test_rig_info(rig).vertex_count;
        assert_memory_equal(raise, turned, bytes);
        fm_rig_info info = fm_test_rig_info(rig);
        float *activations = calloc(info.muscle_count, sizeof(float)), *below = malloc(bytes);
        uint32_t fit;
        assert_non_null(activations);
        assert_non_null(below);
        assert_int_equal(fm_muscles_find(info.muscles, "eyelid_fit_l", &fit), FM_OK);
        activations[fit] = -1.0f; /* the layer clamps it to its range, [0, 1] */
        assert_int_equal(fm_muscles_evaluate(info.muscles, activations, info.muscle_count, below,
                                             12),
                         FM_OK);
        assert_memory_equal(below, rest, bytes);
        free(activations);
        /* The lid tightener drives it with the rotation's share. */
        static const char *const TIGHT[3] = {"orbicularis_oculi_l", "eyelid_upper_l",
                                             "eyelid_fit_l"};
        static const float SHARE[3] = {0.5f, 0.25f, 0.25f};
        float *au7 = fm_test_pose(rig, "AU7L", 1.0f), *shares = pose_muscles(rig, TIGHT, SHARE, 3);
        assert_memory_equal(au7, shares, bytes);
        free(au7);
        free(shares);
        free(below);
        free(raise);
        free(turned);
        free(blink);
        free(half);
        free(rest);
        fm_rig_destroy(rig);
    }
    /* The rest of the face still works: a smile lifts both corners, AU26 opens the mouth. */
    fm_rig *rig = waters_rig(mesh, FM_COMBINE_ADDITIVE);
    mediapipe w; /* the frame and landmarks, as for the MediaPipe face */
    memset(&w, 0, sizeof w);
    w.report = report_of(rig);
    w.scale = w.report.scale;
    float *rest = fm_test_pose(rig, NULL, 0.0f), *smile = smile_of(rig);
    for (int s = 0; s < 2; s++) {
        uint32_t corner = WATERS_LANDMARKS[s].vertex;
        double up = along(&w, rest + 3 * (size_t)corner, smile + 3 * (size_t)corner, 1);
        print_message("Waters, smile: mouth corner %s up %.3f eye distances\n", s ? "r" : "l",
                      up);
        assert_above(up, 0.04);
    }
    float *open = fm_test_pose(rig, "AU26", 1.0f);
    uint32_t lip_up = WATERS_LANDMARKS[2].vertex, lip_low = WATERS_LANDMARKS[3].vertex;
    double opened =
        (fm_test_distance(open, lip_up, lip_low) - fm_test_distance(rest, lip_up, lip_low)) /
        w.scale;
    print_message("Waters, AU26: the lip mids part by %.3f eye distances more than at rest\n",
                  opened);
    assert_above(opened, 0.20);
    free(open);
    free(smile);
    free(rest);
    fm_rig_destroy(rig);
    fm_mesh_destroy(mesh);
}

/* The correctives on a moved, turned and scaled Waters face: the same muscles, every action
 * unit (the lid ones among them) the transformed original's. */
static void the_lid_corrective_follows_a_moved_turned_scaled_face(void **state)
{
    (void)state;
    fm_mesh *mesh = waters_open();
    if (!mesh) {
        print_message("skipped: no reference face data\n");
        skip();
    }
    fm_rig *original = waters_rig(mesh, FM_COMBINE_ADDITIVE);
    double eyes = report_of(original).scale, worst = 0.0;
    static const double scales[] = {1e-2, 0.37, 400.0};
    for (size_t k = 0; k < COUNT_OF(scales); k++) {
        fm_test_similarity m = fm_test_random_similarity(&rng_state, scales[k], 10.0, eyes);
        fm_mesh *moved = fm_test_transformed_copy(mesh, &m, 0);
        fm_rig *rig = waters_rig(moved, FM_COMBINE_ADDITIVE);
        fm_rig_report r = report_of(rig);
        assert_int_equal(fm_test_rig_info(rig).muscle_count,
                         fm_test_rig_info(original).muscle_count);
        assert_true(has_muscle(rig, "eyelid_fit_l"));
        assert_true(has_muscle(rig, "eyelid_fit_r"));
        for (int s = 0; s < 2; s++)
            assert_near(r.lid_closed_gap[s], report_of(original).lid_closed_gap[s], 1e-4);
        double e = largest_error(original, rig, &m, eyes * scales[k]);
        worst = e > worst ? e : worst;
        fm_rig_destroy(rig);
        fm_mesh_destroy(moved);
    }
    print_message("Waters, corrected lids: every action unit within %.3g eye distances of the "
                  "transformed original\n",
                  worst);
    assert_below(worst, 1e-4);
    fm_rig_destroy(original);
    fm_mesh_destroy(mesh);
}

/* ---- failures ------------------------------------------------------------------------------ */

static void expect_failure(const fm_mesh *mesh, const fm_landmark_rig_desc *d, fm_result code,
                           const char *text)
{
    fm_rig *rig = (fm_rig *)(uintptr_t)1;
    fm_error err;
    fm_result r = fm_rig_create_from_landmarks(mesh, d, &rig, &err);
    if (r != code)
        fail_msg("expected %s, got %s: %s", fm_result_string(code), fm_result_string(r),
                 err.message);
    assert_null(rig);
    assert_int_equal(err.code, code);
    if (!strstr(err.message, text))
        fail_msg("'%s' not in: %s", text, err.message);
    assert_non_null(strstr(err.message, "fm_rig_create_from_landmarks: "));
}

static void bad_landmarks_and_arguments_fail_cleanly(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(1);
    uint32_t n;
    fm_landmark_desc *l = fm_test_landmarks(face, &n);
    fm_landmark_rig_desc d;
    fm_landmark_rig_desc_default(&d);

    /* Left and right swapped: the nose points into the head. */
    for (uint32_t i = 0; i < n; i++) {
        size_t len = strlen(l[i].name);
        if (len > 2 && l[i].name[len - 2] == '_' && (l[i].name[len - 1] == 'l' ||
                                                     l[i].name[len - 1] == 'r')) {
            char other[64];
            snprintf(other, sizeof other, "%.*s_%c", (int)(len - 2), l[i].name,
                     l[i].name[len - 1] == 'l' ? 'r' : 'l');
            l[i].vertex = fm_test_landmark(face, other);
        }
    }
    d.landmarks = l;
    d.landmark_count = n;
    expect_failure(face, &d, FM_ERR_RANGE, "swapped");
    free(l);
    l = fm_test_landmarks(face, &n);

    /* A landmark past the mesh. */
    fm_landmark_desc bad = {"chin", 1u << 30};
    d.landmarks = &bad;
    d.landmark_count = 1;
    expect_failure(face, &d, FM_ERR_INDEX_RANGE, "chin");

    /* The mouth at the eyes. */
    fm_landmark_desc level[2] = {{"mouth_corner_l", fm_test_landmark(face, "eye_outer_l")},
                                 {"mouth_corner_r", fm_test_landmark(face, "eye_outer_r")}};
    d.landmarks = level;
    d.landmark_count = 2;
    expect_failure(face, &d, FM_ERR_RANGE, "mouth");

    /* A mesh without landmarks, given only some: the first missing one is named. */
    fm_mesh *grid = fm_test_grid(6, 0.01f);
    fm_landmark_desc some[3] = {{"chin", 1}, {"nose_tip", 2}, {"mouth_corner_l", 3}};
    d.landmarks = some;
    d.landmark_count = 3;
    expect_failure(grid, &d, FM_ERR_NOT_FOUND, "'mouth_corner_r' is missing");

    /* Arguments. */
    fm_rig *rig = (fm_rig *)(uintptr_t)1;
    assert_int_equal(fm_rig_create_from_landmarks(NULL, NULL, &rig, NULL), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_int_equal(fm_rig_create_from_landmarks(face, NULL, NULL, NULL), FM_ERR_INVALID_ARG);
    fm_landmark_rig_desc_default(&d);
    d.mode = 7;
    expect_failure(face, &d, FM_ERR_INVALID_ARG, "mode");
    fm_landmark_rig_desc_default(&d);
    d.flags = 0x10;
    expect_failure(face, &d, FM_ERR_INVALID_ARG, "flags");
    fm_landmark_rig_desc_default(&d);
    d.landmark_count = 2;
    expect_failure(face, &d, FM_ERR_INVALID_ARG, "landmarks");
    fm_landmark_rig_desc_default(&d);
    d.struct_size = 3;
    expect_failure(face, &d, FM_ERR_INVALID_ARG, "struct_size");
    fm_landmark_rig_desc_default(&d);
    d.landmarks_path = "/nonexistent/landmarks.json";
    expect_failure(face, &d, FM_ERR_IO, "/nonexistent/landmarks.json");

    free(l);
    fm_mesh_destroy(grid);
    fm_mesh_destroy(face);
}

static void an_eye_without_lid_geometry_is_reported_not_refused(void **state)
{
    (void)state;
    /* The built-in face without its groups, told that the left lid's upper and lower mids are
     * one vertex: no lid to close there. The rig still builds, with every action unit; the
     * left lid stays still, the right one closes; the report warns; STRICT refuses. */
    fm_mesh *face = fm_test_builtin_face(1);
    const fm_test_similarity identity = fm_test_identity();
    fm_mesh *bare = fm_test_transformed_copy(face, &identity, 0);
    fm_landmark_desc shut = {"eyelid_lower_mid_l", fm_test_landmark(face, "eyelid_upper_mid_l")};
    fm_landmark_rig_desc d;
    fm_landmark_rig_desc_default(&d);
    d.landmarks = &shut;
    d.landmark_count = 1;
    fm_rig *rig = fm_test_landmark_rig(bare, &d);
    fm_rig_report r = report_of(rig);
    /* Every unit but the tongue's two: without groups the mesh has no tongue (its eyeballs
     * are found, loose parts by the eyes). */
    assert_int_equal(fm_test_rig_info(rig).action_unit_count, 68);
    assert_float_exact(r.lid_closed_gap[0], -1.0);
    assert_below(r.lid_closed_gap[1], 0.10);
    assert_true(r.warning_count >= 1);
    assert_non_null(strstr(r.text, "warning: eye_l has no lid geometry"));
    float *rest = fm_test_pose(rig, NULL, 0.0f), *blink = fm_test_pose(rig, "AU45L", 1.0f);
    assert_memory_equal(rest, blink, 12 * (size_t)fm_test_rig_info(rig).vertex_count);
    free(rest);
    free(blink);
    fm_rig_destroy(rig);
    d.flags = FM_LANDMARK_RIG_STRICT;
    expect_failure(bare, &d, FM_ERR_RANGE, "no lid geometry");
    fm_mesh_destroy(bare);
    fm_mesh_destroy(face);
}

static fm_result make_rig(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_landmark_rig_desc d;
    fm_landmark_rig_desc_default(&d);
    d.allocator = allocator;
    return fm_rig_create_from_landmarks(ctx, &d, (fm_rig **)made, err);
}

static void every_allocation_failure_is_clean(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(1);
    fm_test_alloc ta;
    void *made = NULL;
    fm_error err;
    long n = fm_test_fail_each_allocation(&ta, 200, make_rig, face, &made, &err);
    print_message("fm_rig_create_from_landmarks: %ld allocation points, each failure clean\n",
                  n - 1);
    fm_rig_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    fm_mesh_destroy(face);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_default_rig_is_the_builtin_face_rigged_from_its_landmarks),
        cmocka_unit_test(a_rig_made_otherwise_reports_nothing),
        cmocka_unit_test(a_moved_turned_scaled_face_gets_the_moved_turned_scaled_rig),
        cmocka_unit_test(the_mediapipe_face_smiles_opens_and_blinks),
        cmocka_unit_test(lips_apart_at_rest_close_at_every_bilabial),
        cmocka_unit_test(the_seal_follows_a_moved_turned_scaled_face),
        cmocka_unit_test(waters_face_closes_its_lids_smiles_and_opens),
        cmocka_unit_test(the_lid_corrective_follows_a_moved_turned_scaled_face),
        cmocka_unit_test(an_eye_without_lid_geometry_is_reported_not_refused),
        cmocka_unit_test(bad_landmarks_and_arguments_fail_cleanly),
        cmocka_unit_test(every_allocation_failure_is_clean),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
