/* The completed face's parts on the default rig: gaze (the gaze units and fm_face_look_at), the
 * teeth behind the lips, the jaw turning the lower teeth and the tongue, and the tongue in
 * speech. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

#define DEG (PI / 180.0)

/* Membership of every vertex in a group (malloc'd, n bytes). */
static unsigned char *in_group(const fm_mesh *mesh, const char *name)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    unsigned char *in = calloc(n, 1);
    assert_non_null(in);
    fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, name));
    for (uint32_t i = 0; i < g.count; i++)
        in[g.vertices[i]] = g.weights ? g.weights[i] > 0.0f : 1;
    return in;
}

static void sub3(const float *a, const double *b, double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = (double)a[i] - b[i];
}

static double angle_between(const double a[3], const double b[3])
{
    double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                   a[0] * b[1] - a[1] * b[0]};
    return atan2(sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]), d);
}

/* The pivot of a gaze rotation, as built. */
static void pivot_of(const fm_rig *rig, const char *muscle, double out[3])
{
    const fm_muscles *layer = fm_test_rig_info(rig).muscles;
    uint32_t m;
    assert_int_equal(fm_muscles_find(layer, muscle, &m), FM_OK);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    assert_int_equal(fm_muscles_get_muscle(layer, m, &d, NULL), FM_OK);
    assert_int_equal(d.kind, FM_MUSCLE_ROTATION);
    for (int i = 0; i < 3; i++)
        out[i] = d.pivot[i];
}

/* ---- gaze ------------------------------------------------------------------------------------ */

static void the_gaze_units_exist_and_turn_the_eyes_the_named_way(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_mesh *mesh = fm_test_rig_info(rig).mesh;
    uint32_t pupil = fm_test_landmark(mesh, "eye_centre_l");
    float *rest = fm_test_positions(mesh);
    /* AU61 to the subject's left (+x), AU62 right, AU63 up (+y), AU64 down. */
    static const struct {
        const char *unit;
        int axis;
        double sign;
    } rows[] = {{"AU61", 0, 1.0}, {"AU62", 0, -1.0}, {"AU63", 1, 1.0}, {"AU64", 1, -1.0}};
    for (size_t k = 0; k < COUNT_OF(rows); k++) {
        float *pos = fm_test_pose(rig, rows[k].unit, 1.0f);
        double moved = pos[3 * pupil + rows[k].axis] - rest[3 * pupil + rows[k].axis];
        assert_above(rows[k].sign * moved, 0.005); /* a 12 mm eye turned 30 degrees or more */
        free(pos);
    }
    free(rest);
    fm_rig_destroy(rig);
}

static void gaze_moves_only_the_eyeballs_and_the_upper_lids_by_the_stated_amount(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    unsigned char *eye_l = in_group(f.mesh, "eyeball_l"), *eye_r = in_group(f.mesh, "eyeball_r");
    /* The lid follows vertical gaze: AU63 raises it by 0.15 of a closure, AU64 lowers it by
     * 0.3 (docs/manual.md 9.3); sideways gaze leaves it. */
    static const struct {
        const char *unit;
        float lid;
    } rows[] = {{"AU61", 0.0f}, {"AU62", 0.0f}, {"AU63", -0.15f}, {"AU64", 0.3f}};
    float *lids = malloc(sizeof(float) * 3 * f.n);
    assert_non_null(lids);
    for (size_t k = 0; k < COUNT_OF(rows); k++) {
        /* The lids alone, through the muscles the unit drives besides the eyes. */
        fm_face_reset(f.face);
        const char *lid_muscles[] = {"eyelid_upper_l", "eyelid_upper_r", "eyelid_fit_l",
                                     "eyelid_fit_r"};
        for (size_t m = 0; m < COUNT_OF(lid_muscles); m++) {
            uint32_t index;
            if (fm_muscles_find(f.layer, lid_muscles[m], &index) != FM_OK)
                continue;
            /* the correctives follow only a closing lid (never below 0) */
            float v = m >= 2 && rows[k].lid < 0.0f ? 0.0f : rows[k].lid;
            assert_int_equal(fm_face_set_muscle(f.face, lid_muscles[m], v, NULL), FM_OK);
        }
        assert_int_equal(fm_face_evaluate(f.face, lids, 12), FM_OK);
        fm_face_reset(f.face);
        assert_int_equal(fm_face_set_action_unit(f.face, rows[k].unit, 1.0f, NULL), FM_OK);
        assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
        uint32_t eyes_moved = 0;
        for (uint32_t v = 0; v < f.n; v++) {
            if (eye_l[v] || eye_r[v]) {
                eyes_moved += f.pos[3 * v] != f.rest[3 * v] ||
                              f.pos[3 * v + 1] != f.rest[3 * v + 1] ||
                              f.pos[3 * v + 2] != f.rest[3 * v + 2];
                continue;
            }
            for (int i = 0; i < 3; i++)
                assert_near(f.pos[3 * v + i], lids[3 * v + i], 1e-7);
        }
        assert_above(eyes_moved, 0);
    }
    free(lids);
    free(eye_l);
    free(eye_r);
    fm_test_fixture_close(&f);
}

static void one_gaze_unit_turns_each_eyeball_rigidly_about_its_centre(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_mesh *mesh = fm_test_rig_info(rig).mesh;
    float *rest = fm_test_positions(mesh);
    static const char *const units[] = {"AU61", "AU62", "AU63", "AU64"};
    static const double angles[] = {35.0 * DEG, 35.0 * DEG, 30.0 * DEG, 30.0 * DEG};
    for (int side = 0; side < 2; side++) {
        double centre[3];
        pivot_of(rig, side ? "eye_yaw_r" : "eye_yaw_l", centre);
        fm_vertex_group_desc g =
            fm_test_group_at(mesh, fm_test_group(mesh, side ? "eyeball_r" : "eyeball_l"));
        uint32_t pupil = fm_test_landmark(mesh, side ? "eye_centre_r" : "eye_centre_l");
        for (size_t k = 0; k < COUNT_OF(units); k++) {
            float *pos = fm_test_pose(rig, units[k], 1.0f);
            for (uint32_t i = 0; i < g.count; i++) {
                uint32_t v = g.vertices[i];
                double a[3], b[3];
                sub3(&rest[3 * v], centre, a);
                sub3(&pos[3 * v], centre, b);
                double ra = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
                double rb = sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
                assert_near(rb, ra, 1e-6 * (1.0 + ra));
            }
            double a[3], b[3];
            sub3(&rest[3 * pupil], centre, a);
            sub3(&pos[3 * pupil], centre, b);
            assert_near(angle_between(a, b), angles[k], 1e-5);
            free(pos);
        }
    }
    free(rest);
    fm_rig_destroy(rig);
}

static void gaze_left_and_right_are_mirror_images(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    float *left = malloc(sizeof(float) * 3 * f.n);
    assert_non_null(left);
    /* Both eyes to the left mirror both to the right; the left eye to its left mirrors the
     * right eye to its right (ARKit's eyeLookOutLeft and eyeLookOutRight). */
    static const char *const pairs[][2] = {{"AU61", "AU62"}, {"AU61L", "AU62R"},
                                           {"AU62L", "AU61R"}, {"AU63L", "AU63R"},
                                           {"AU64L", "AU64R"}};
    for (size_t k = 0; k < COUNT_OF(pairs); k++) {
        fm_face_reset(f.face);
        assert_int_equal(fm_face_set_action_unit(f.face, pairs[k][0], 0.7f, NULL), FM_OK);
        assert_int_equal(fm_face_evaluate(f.face, left, 12), FM_OK);
        fm_face_reset(f.face);
        assert_int_equal(fm_face_set_action_unit(f.face, pairs[k][1], 0.7f, NULL), FM_OK);
        assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
        assert_below(fm_test_mirror_error(left, f.pos, f.mirror, f.n), 1e-6 * f.height);
    }
    free(left);
    fm_test_fixture_close(&f);
}

/* After fm_face_look_at(target), the angle between each eye's posed forward line (pivot to the
 * posed pupil) and the line from its pivot to the target. */
static double look_error(fm_test_fixture *f, const float target[3], int32_t *reached)
{
    fm_error err;
    if (fm_face_look_at(f->face, target, reached, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_face_evaluate(f->face, f->pos, 12), FM_OK);
    double worst = 0.0;
    for (int side = 0; side < 2; side++) {
        double pivot[3], a[3], b[3];
        pivot_of(f->rig, side ? "eye_yaw_r" : "eye_yaw_l", pivot);
        uint32_t pupil = fm_test_landmark(f->mesh, side ? "eye_centre_r" : "eye_centre_l");
        sub3(&f->pos[3 * pupil], pivot, a);
        sub3(target, pivot, b);
        double e = angle_between(a, b);
        worst = e > worst ? e : worst;
    }
    return worst;
}

static void look_at_points_both_eyes_at_the_target_within_a_degree(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    /* Targets from 25 cm to 3 m away, up to about 25 degrees off in each direction and both
     * together (within the limits: 35 sideways, 30 up and down). */
    double worst = 0.0;
    uint32_t seed = 7;
    for (int i = 0; i < 200; i++) {
        double dist = 0.25 + 2.75 * fm_test_random(&seed);
        double yaw = (fm_test_random(&seed) * 2.0 - 1.0) * 25.0 * DEG;
        double pitch = (fm_test_random(&seed) * 2.0 - 1.0) * 22.0 * DEG;
        float target[3] = {(float)(dist * sin(yaw) * cos(pitch)), (float)(dist * sin(pitch)),
                           (float)(dist * cos(yaw) * cos(pitch))};
        int32_t reached = 0;
        double e = look_error(&f, target, &reached);
        assert_int_equal(reached, 1);
        worst = e > worst ? e : worst;
    }
    print_message("look-at: largest gaze error %.2e degrees over 200 targets\n", worst / DEG);
    assert_below(worst, 1.0 * DEG);
    fm_test_fixture_close(&f);
}

static void a_near_target_makes_the_eyes_converge(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    const float target[3] = {0.0f, 0.0f, 0.20f};
    int32_t reached = 0;
    assert_below(look_error(&f, target, &reached), 1.0 * DEG);
    assert_int_equal(reached, 1);
    float activations[256];
    uint32_t m = f.muscles, yaw_l, yaw_r;
    assert_true(m <= COUNT_OF(activations));
    assert_int_equal(fm_face_get_activations(f.face, activations, m), FM_OK);
    assert_int_equal(fm_muscles_find(f.layer, "eye_yaw_l", &yaw_l), FM_OK);
    assert_int_equal(fm_muscles_find(f.layer, "eye_yaw_r", &yaw_r), FM_OK);
    /* the left eye turns right (toward the nose), the right eye left, by the same angle */
    assert_below(activations[yaw_l], -0.05);
    assert_near(activations[yaw_r], -activations[yaw_l], 1e-6);
    fm_test_fixture_close(&f);
}

static void look_at_limits_the_eyes_and_says_so(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    const float behind_left[3] = {1.0f, 0.0f, 0.2f}; /* 80 degrees to the left */
    int32_t reached = 1;
    assert_int_equal(fm_face_look_at(f.face, behind_left, &reached, NULL), FM_OK);
    assert_int_equal(reached, 0);
    float activations[256];
    assert_int_equal(fm_face_get_activations(f.face, activations, f.muscles), FM_OK);
    uint32_t yaw_l;
    assert_int_equal(fm_muscles_find(f.layer, "eye_yaw_l", &yaw_l), FM_OK);
    assert_near(activations[yaw_l], 1.0, 0.0);
    /* NULL looks ahead again: the rest pose. */
    assert_int_equal(fm_face_look_at(f.face, NULL, &reached, NULL), FM_OK);
    assert_int_equal(reached, 1);
    assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
    assert_memory_equal(f.pos, f.rest, sizeof(float) * 3 * f.n);
    fm_test_fixture_close(&f);
}

static void look_at_adds_to_the_gaze_units(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    const float ahead[3] = {0.0f, 0.0f, 1000.0f};
    assert_int_equal(fm_face_look_at(f.face, ahead, NULL, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU61", 0.5f, NULL), FM_OK);
    float activations[256];
    assert_int_equal(fm_face_get_activations(f.face, activations, f.muscles), FM_OK);
    uint32_t yaw_l;
    assert_int_equal(fm_muscles_find(f.layer, "eye_yaw_l", &yaw_l), FM_OK);
    /* a target 1 km ahead needs almost nothing; AU61 0.5 drives the yaw by 0.5 */
    assert_near(activations[yaw_l], 0.5, 1e-3);
    fm_test_fixture_close(&f);
}

static void look_at_fails_cleanly(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    const float left[3] = {0.3f, 0.0f, 0.5f};
    assert_int_equal(fm_face_look_at(f.face, left, NULL, NULL), FM_OK);
    float before[256], after[256];
    assert_int_equal(fm_face_get_activations(f.face, before, f.muscles), FM_OK);
    fm_error err;
    int32_t reached = 1;
    assert_int_equal(fm_face_look_at(NULL, left, &reached, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(reached, 0);
    const float nan_target[3] = {0.0f, NAN, 1.0f};
    assert_int_equal(fm_face_look_at(f.face, nan_target, NULL, &err), FM_ERR_NOT_FINITE);
    assert_non_null(strstr(err.message, "fm_face_look_at"));
    double pivot[3];
    pivot_of(f.rig, "eye_yaw_l", pivot);
    const float at_pivot[3] = {(float)pivot[0], (float)pivot[1], (float)pivot[2]};
    assert_int_equal(fm_face_look_at(f.face, at_pivot, NULL, &err), FM_ERR_RANGE);
    assert_non_null(strstr(err.message, "left eye"));
    assert_int_equal(fm_face_get_activations(f.face, after, f.muscles), FM_OK);
    assert_memory_equal(before, after, sizeof(float) * f.muscles);
    fm_test_fixture_close(&f);
    /* A rig without gaze rotations: one linear muscle. */
    fm_mesh *grid = fm_test_grid(2, 0.1f);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    d.name = "pull";
    d.target[1] = 0.1f;
    fm_muscles *layer = fm_test_layer(grid, &d, 1, FM_COMBINE_ADDITIVE);
    const char *channel = "pull";
    float weight = 1.0f;
    fm_action_unit_desc u;
    fm_action_unit_desc_default(&u);
    u.name = "AU1";
    u.channel_count = 1;
    u.muscles = &channel;
    u.weights = &weight;
    fm_rig *rig = fm_test_rig(layer, &u, 1);
    fm_face *face = fm_test_face(rig, NULL, NULL);
    assert_int_equal(fm_face_look_at(face, left, NULL, &err), FM_ERR_UNSUPPORTED);
    assert_non_null(strstr(err.message, "eye_yaw_l"));
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(grid);
}

/* ---- teeth, jaw and tongue ---------------------------------------------------------------- */

/* Whether the ray from p along +z meets the triangle (a, b, c) in front of p; *hit_z its depth
 * there. The built-in face looks along +z. Edges count as inside (eps), so that a ray through
 * the closed slit, where the two lips' rows coincide, meets one of them. */
static int ray_hits(const float *p, const float *a, const float *b, const float *c, double *hit_z)
{
    double d = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if (fabs(d) < 1e-14)
        return 0;
    double u = ((p[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (p[1] - a[1])) / d;
    double v = ((b[0] - a[0]) * (p[1] - a[1]) - (p[0] - a[0]) * (b[1] - a[1])) / d;
    const double eps = 1e-6;
    if (u < -eps || v < -eps || u + v > 1.0 + eps)
        return 0;
    *hit_z = a[2] + u * (b[2] - a[2]) + v * (c[2] - a[2]);
    return 1;
}

/* The smallest depth by which the part's vertices lie behind the skin in front of them, in
 * metres (negative: a vertex in front of the skin), and how many vertices no skin covers. */
static double depth_behind_skin(const fm_mesh *mesh, const float *pos, const char *part,
                                uint32_t *uncovered)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    unsigned char *skin = in_group(mesh, "skin");
    fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, part));
    double least = HUGE_VAL;
    *uncovered = 0;
    for (uint32_t i = 0; i < g.count; i++) {
        const float *p = &pos[3 * g.vertices[i]];
        double nearest = HUGE_VAL;
        int covered = 0;
        for (uint32_t poly = 0; poly < info.polygon_count; poly++) {
            uint32_t first = info.polygon_first[poly], count = info.polygon_first[poly + 1] - first;
            const uint32_t *c = &info.indices[first];
            if (!skin[c[0]])
                continue;
            for (uint32_t k = 1; k + 1 < count; k++) {
                double z;
                if (!ray_hits(p, &pos[3 * c[0]], &pos[3 * c[k]], &pos[3 * c[k + 1]], &z))
                    continue;
                covered = 1;
                nearest = fmin(nearest, fabs(z - p[2]) * (z >= p[2] ? 1.0 : -1.0));
            }
        }
        if (!covered)
            (*uncovered)++;
        else
            least = fmin(least, nearest);
    }
    free(skin);
    return least;
}

static void the_teeth_stay_behind_the_closed_lips(void **state)
{
    (void)state;
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    /* At rest, and with the lips pressed shut as for P, B, M (PP: AU24 at 0.5). */
    const char *parts[] = {"teeth_upper", "teeth_lower"};
    for (int pose = 0; pose < 2; pose++) {
        fm_face_reset(f.face);
        if (pose)
            assert_int_equal(fm_face_set_action_unit(f.face, "AU24", 0.5f, NULL), FM_OK);
        assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
        for (size_t k = 0; k < COUNT_OF(parts); k++) {
            uint32_t uncovered = 0;
            double depth = depth_behind_skin(f.mesh, f.pos, parts[k], &uncovered);
            print_message("%s %s: at least %.2f mm behind the skin, %u vertices uncovered\n",
                          parts[k], pose ? "at AU24 0.5" : "at rest", 1000.0 * depth,
                          (unsigned)uncovered);
            assert_int_equal(uncovered, 0);
            assert_above(depth, 0.0005);
        }
    }
    fm_test_fixture_close(&f);
}

static void the_jaw_turns_the_lower_teeth_and_tongue_and_leaves_the_upper_teeth(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_mesh *mesh = fm_test_rig_info(rig).mesh;
    float *rest = fm_test_positions(mesh);
    float *open = fm_test_pose(rig, "AU27", 1.0f);
    const fm_muscles *layer = fm_test_rig_info(rig).muscles;
    uint32_t jaw;
    assert_int_equal(fm_muscles_find(layer, "jaw", &jaw), FM_OK);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    assert_int_equal(fm_muscles_get_muscle(layer, jaw, &d, NULL), FM_OK);
    assert_string_equal(d.weight_group, "jaw_bone");
    const char *moving[] = {"teeth_lower", "tongue"};
    for (size_t k = 0; k < COUNT_OF(moving); k++) {
        fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, moving[k]));
        for (uint32_t i = 0; i < g.count; i++) {
            uint32_t v = g.vertices[i];
            /* turned by the jaw's full angle about its pivot: the distance to the axis is kept
             * and the vertex moved down */
            double a[3], b[3], pivot[3] = {d.pivot[0], d.pivot[1], d.pivot[2]};
            sub3(&rest[3 * v], pivot, a);
            sub3(&open[3 * v], pivot, b);
            double ra = hypot(a[1], a[2]), rb = hypot(b[1], b[2]);
            assert_near(rb, ra, 1e-6);
            assert_near(b[0], a[0], 1e-6);
            double turned = atan2(a[1], a[2]) - atan2(b[1], b[2]);
            assert_near(fabs(turned), (double)d.angle_per_unit, 1e-4);
        }
    }
    fm_vertex_group_desc upper = fm_test_group_at(mesh, fm_test_group(mesh, "teeth_upper"));
    for (uint32_t i = 0; i < upper.count; i++)
        for (int c = 0; c < 3; c++)
            assert_float_exact(open[3 * upper.vertices[i] + c], rest[3 * upper.vertices[i] + c]);
    free(open);
    free(rest);
    fm_rig_destroy(rig);
}

static void the_tongue_rises_to_the_ridge_and_shows_between_the_teeth(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_mesh *mesh = fm_test_rig_info(rig).mesh;
    float *rest = fm_test_positions(mesh);
    uint32_t tip = fm_test_landmark(mesh, "tongue_tip");
    uint32_t upper = fm_test_landmark(mesh, "teeth_upper_mid");
    uint32_t lower = fm_test_landmark(mesh, "teeth_lower_mid");
    uint32_t lip = fm_test_landmark(mesh, "lip_lower_mid");
    float *up = fm_test_pose(rig, "tongue_up", 1.0f);
    /* raised: the tip at the height of the upper teeth or above, behind them */
    assert_above(up[3 * tip + 1], rest[3 * upper + 1]);
    assert_below(up[3 * tip + 2], rest[3 * upper + 2]);
    assert_above(up[3 * tip + 1] - rest[3 * tip + 1], 0.005);
    float *out = fm_test_pose(rig, "AU19", 1.0f);
    /* shown: the tip past the lower teeth and out to the lower lip */
    assert_above(out[3 * tip + 2], rest[3 * lower + 2]);
    assert_above(out[3 * tip + 2], rest[3 * lip + 2] - 0.002);
    free(out);
    free(up);
    free(rest);
    fm_rig_destroy(rig);
}

static void speech_raises_the_tongue_for_t_d_n_l_and_th_only(void **state)
{
    (void)state;
    fm_test_face_track s;
    fm_test_face_track_open(&s, NULL);
    const fm_rig *rig = fm_test_face_info(s.face).rig;
    uint32_t units = fm_test_rig_info(rig).action_unit_count, tongue;
    assert_int_equal(fm_rig_find_action_unit(rig, "tongue_up", &tongue), FM_OK);
    float *values = calloc(units, sizeof(float));
    assert_non_null(values);
    static const struct {
        const char *phoneme;
        int raised;
    } sentence[] = {{"sil", 0}, {"AA", 0}, {"T", 1}, {"AA", 0}, {"N", 1}, {"IY", 0}, {"L", 1},
                    {"OW", 0},  {"K", 0},  {"AE", 0}, {"D", 1}, {"AA", 0}, {"TH", 1}, {"sil", 0}};
    double t = 0.0, centre[COUNT_OF(sentence)];
    for (size_t i = 0; i < COUNT_OF(sentence); i++) {
        uint32_t ph;
        assert_int_equal(fm_phoneme_find(sentence[i].phoneme, &ph, NULL, NULL), FM_OK);
        double length = sentence[i].raised ? 0.08 : 0.14;
        assert_int_equal(fm_track_add_phoneme(s.track, t, t + length, ph, 1.0f, NULL), FM_OK);
        centre[i] = t + 0.5 * length;
        t += length;
    }
    double least_up = 1.0, most_down = 0.0;
    for (size_t i = 1; i + 1 < COUNT_OF(sentence); i++) {
        assert_int_equal(fm_track_evaluate(s.track, centre[i], values, units, NULL), FM_OK);
        if (sentence[i].raised)
            least_up = fmin(least_up, values[tongue]);
        else
            most_down = fmax(most_down, values[tongue]);
    }
    print_message("tongue_up at the centres: at least %.2f at T D N L TH, at most %.2f "
                  "elsewhere\n",
                  least_up, most_down);
    assert_above(least_up, 0.25);
    assert_below(most_down, 0.2);
    free(values);
    fm_test_face_track_close(&s);
}

static void a_mesh_with_its_own_teeth_gets_an_inferred_jaw_bone(void **state)
{
    (void)state;
    /* The built-in face without its painted jaw_bone: the rig infers it from jaw, teeth_lower
     * and tongue, and the jaw turns the lower teeth. */
    fm_mesh *face = fm_test_builtin_face(0);
    fm_test_mesh_copy c;
    fm_test_mesh_copy_open(&c, face);
    uint32_t kept = 0;
    for (uint32_t g = 0; g < c.desc.group_count; g++)
        if (strcmp(c.groups[g].name, "jaw_bone") != 0)
            c.groups[kept++] = c.groups[g];
    assert_int_equal(kept + 1, c.desc.group_count);
    c.desc.group_count = kept;
    fm_mesh *mesh = fm_test_mesh_copy_create(&c);
    fm_rig *rig = fm_test_landmark_rig(mesh, NULL);
    const fm_mesh *rigged = fm_test_rig_info(rig).mesh;
    fm_vertex_group_desc bone = fm_test_group_at(rigged, fm_test_group(rigged, "jaw_bone"));
    fm_vertex_group_desc teeth = fm_test_group_at(rigged, fm_test_group(rigged, "teeth_lower"));
    uint32_t found = 0;
    for (uint32_t i = 0; i < teeth.count; i++)
        for (uint32_t k = 0; k < bone.count; k++)
            found += bone.vertices[k] == teeth.vertices[i] && bone.weights[k] == 1.0f;
    assert_int_equal(found, teeth.count);
    fm_rig_destroy(rig);
    fm_mesh_destroy(mesh);
    fm_test_mesh_copy_close(&c);
    fm_mesh_destroy(face);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(the_gaze_units_exist_and_turn_the_eyes_the_named_way),
        cmocka_unit_test(gaze_moves_only_the_eyeballs_and_the_upper_lids_by_the_stated_amount),
        cmocka_unit_test(one_gaze_unit_turns_each_eyeball_rigidly_about_its_centre),
        cmocka_unit_test(gaze_left_and_right_are_mirror_images),
        cmocka_unit_test(look_at_points_both_eyes_at_the_target_within_a_degree),
        cmocka_unit_test(a_near_target_makes_the_eyes_converge),
        cmocka_unit_test(look_at_limits_the_eyes_and_says_so),
        cmocka_unit_test(look_at_adds_to_the_gaze_units),
        cmocka_unit_test(look_at_fails_cleanly),
        cmocka_unit_test(the_teeth_stay_behind_the_closed_lips),
        cmocka_unit_test(the_jaw_turns_the_lower_teeth_and_tongue_and_leaves_the_upper_teeth),
        cmocka_unit_test(the_tongue_rises_to_the_ridge_and_shows_between_the_teeth),
        cmocka_unit_test(speech_raises_the_tongue_for_t_d_n_l_and_th_only),
        cmocka_unit_test(a_mesh_with_its_own_teeth_gets_an_inferred_jaw_bone),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
