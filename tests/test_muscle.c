/* Muscle layer (lib/muscle/muscle.c, lib/muscle/formula.h): each formula against values
 * computed by hand or in double from the formula's text, every rejected descriptor, and how
 * descriptors of other sizes are read. Float results computed in double by a test are compared
 * within TOL: a few ulps of values near 1. */
#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* How many vertices muscle i of the layer can move (the test fails on an error). */
static uint32_t influence_of(const fm_muscles *layer, uint32_t i)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
    uint32_t count = UINT32_MAX;
    assert_int_equal(fm_muscles_get_muscle(layer, i, &d, &count), FM_OK);
    return count;
}

/* Muscle i of the layer as built (the test fails on an error). */
static fm_muscle_desc built(const fm_muscles *layer, uint32_t i)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
    assert_int_equal(fm_muscles_get_muscle(layer, i, &d, NULL), FM_OK);
    return d;
}

/* Evaluates one muscle at activation t over the points, in both modes, and checks that the
 * two agree (a single muscle from rest is the same in either). */
static void evaluate_one(const float *xyz, uint32_t n, const fm_muscle_desc *md, float t,
                         float *out)
{
    fm_mesh *mesh = fm_test_points(xyz, n);
    fm_muscles *add = fm_test_layer(mesh, md, 1, FM_COMBINE_ADDITIVE);
    fm_muscles *seq = fm_test_layer(mesh, md, 1, FM_COMBINE_SEQUENTIAL);
    float *other = malloc(sizeof(float) * 3 * n);
    assert_int_equal(fm_muscles_evaluate(add, &t, 1, out, 12), FM_OK);
    assert_int_equal(fm_muscles_evaluate(seq, &t, 1, other, 12), FM_OK);
    for (uint32_t i = 0; i < 3 * n; i++)
        assert_float_equal(out[i], other[i], TOL);
    free(other);
    fm_muscles_destroy(add);
    fm_muscles_destroy(seq);
    fm_mesh_destroy(mesh);
}

static fm_muscle_desc linear(float radius)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    d.name = "linear";
    d.target[1] = 2.0f; /* Pd - Po = (0, 2, 0) */
    d.radius = radius;
    return d;
}

static void linear_muscle_moves_half_at_half_radius(void **state)
{
    (void)state;
    /* d = R / 2: w = (1 + cos(pi / 2)) / 2 = 1/2, so P moves by (Pd - Po) t / 2 = (0, 0.5, 0). */
    const float p[] = {2, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    float out[3];
    evaluate_one(p, 1, &d, 0.5f, out);
    assert_float_equal(out[0], 2.0, TOL);
    assert_float_equal(out[1], 0.5, TOL);
    assert_float_equal(out[2], 0.0, TOL);
}

static void linear_muscle_moves_fully_at_force_point(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    float out[3];
    evaluate_one(p, 1, &d, 0.75f, out);
    assert_float_exact(out[0], 0.0f); /* w(0) = 1 exactly */
    assert_float_exact(out[1], 1.5f);
    assert_float_exact(out[2], 0.0f);
}

static void linear_muscle_weight_follows_the_cosine(void **state)
{
    (void)state;
    /* d = R / 4 and d = 3R / 4, off-axis, with t = 1. */
    const float p[] = {0, 0, 1, 3, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    float out[6];
    evaluate_one(p, 2, &d, 1.0f, out);
    double w1 = (1.0 + cos(PI * 0.25)) / 2.0, w3 = (1.0 + cos(PI * 0.75)) / 2.0;
    assert_float_equal(out[1], 2.0 * w1, TOL);
    assert_float_equal(out[4], 2.0 * w3, TOL);
    /* All motion is parallel to Pd - Po: x and z do not change. */
    assert_float_exact(out[0], 0.0f);
    assert_float_exact(out[2], 1.0f);
    assert_float_exact(out[3], 3.0f);
    assert_float_exact(out[5], 0.0f);
}

static void linear_muscle_does_not_move_at_or_beyond_radius(void **state)
{
    (void)state;
    /* The literal cosine would give w(1.5 R) = 1/2 again; the clamp keeps it 0. */
    const float p[] = {4, 0, 0, 0, 6, 0, 0, 0, 8};
    fm_muscle_desc d = linear(4.0f);
    d.flags = FM_MUSCLE_HAS_BOX; /* a box large enough to hold every point */
    for (int i = 0; i < 3; i++) {
        d.box_min[i] = -10.0f;
        d.box_max[i] = 10.0f;
    }
    float out[9];
    evaluate_one(p, 3, &d, 1.0f, out);
    assert_memory_equal(out, p, sizeof p);
}

static void linear_influence_excludes_vertices_at_exactly_the_radius(void **state)
{
    (void)state;
    /* R = 1: the points at d = 1 (exact in float) are at the edge, not inside, so only the
     * one at d = 1/2 is listed. */
    const float p[] = {1, 0, 0, 0.5f, 0, 0, 0, -1, 0};
    fm_mesh *mesh = fm_test_points(p, 3);
    fm_muscle_desc d = linear(1.0f);
    fm_muscles *layer = fm_test_layer(mesh, &d, 1, FM_COMBINE_ADDITIVE);
    assert_int_equal(influence_of(layer, 0), 1);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void sequential_formulas_leave_points_carried_beyond_their_radius(void **state)
{
    (void)state;
    /* In sequential mode a muscle sees the point where the earlier ones left it. The point
     * starts at d = 1/2 from the second muscle's centre (R = 1), so that muscle lists it; the
     * first carries it by Pd - Po = (0.3, 0.8, 0) at w(0) = 1 to (0.8, 0.8, 0), d = 1.13 > R,
     * still inside the second muscle's box [-1, 1]^3. There the linear and sphincter weights
     * are 0 and the pinch does not reach, so the point stays where the first muscle put it:
     * exactly (0.8f, 0.8f, 0), since 0.8f - 0.5f and 0.5f + that are exact in float. */
    const float p[] = {0.5f, 0, 0};
    const fm_muscle_kind kinds[] = {FM_MUSCLE_LINEAR, FM_MUSCLE_PINCH, FM_MUSCLE_SPHINCTER};
    fm_mesh *mesh = fm_test_points(p, 1);
    for (size_t k = 0; k < COUNT_OF(kinds); k++) {
        fm_muscle_desc ms[2];
        fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
        ms[0].name = "carry";
        ms[0].origin[0] = 0.5f;
        ms[0].target[0] = 0.8f, ms[0].target[1] = 0.8f;
        fm_muscle_desc_default(&ms[1], kinds[k]);
        ms[1].name = "beyond";
        ms[1].target[0] = -0.5f, ms[1].target[1] = 0.5f;
        fm_muscles *layer = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
        assert_int_equal(influence_of(layer, 1), 1);
        const float a[2] = {1.0f, 1.0f};
        float out[3];
        assert_int_equal(fm_muscles_evaluate(layer, a, 2, out, 12), FM_OK);
        if (!(out[0] == 0.8f && out[1] == 0.8f && out[2] == 0.0f))
            print_message("kind %d moved the point to (%.9g, %.9g, %.9g)\n", (int)kinds[k],
                          (double)out[0], (double)out[1], (double)out[2]);
        assert_float_exact(out[0], 0.8f);
        assert_float_exact(out[1], 0.8f);
        assert_float_exact(out[2], 0.0f);
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void linear_muscle_does_not_move_outside_its_box(void **state)
{
    (void)state;
    /* Both points are within R; the box holds only the first. */
    const float p[] = {0.5f, 0, 0, -0.5f, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    d.flags = FM_MUSCLE_HAS_BOX;
    d.box_min[0] = 0.0f, d.box_min[1] = -1.0f, d.box_min[2] = -1.0f;
    d.box_max[0] = 1.0f, d.box_max[1] = 1.0f, d.box_max[2] = 1.0f;
    float out[6];
    evaluate_one(p, 2, &d, 1.0f, out);
    assert_true(out[1] > 1.0f);
    assert_memory_equal(out + 3, p + 3, 3 * sizeof(float));
}

static void pinch_muscle_moves_toward_target_by_inverse_distance(void **state)
{
    (void)state;
    /* Po = 0, Pd = (0, 3, 0), P = (1, 0, 0): |Po - P| = 1, so P' = P + (Pd - P) t / 2. */
    const float p[] = {1, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_PINCH);
    d.name = "pinch";
    d.target[1] = 3.0f;
    d.radius = 10.0f;
    float out[3];
    evaluate_one(p, 1, &d, 0.5f, out);
    assert_float_equal(out[0], 0.75, TOL);
    assert_float_equal(out[1], 0.75, TOL);
    assert_float_equal(out[2], 0.0, TOL);
}

static void pinch_muscle_moves_each_axis_toward_the_target(void **state)
{
    (void)state;
    /* Every coordinate of P and Pd differs, so a mix-up of axes would show. |Po - P| =
     * sqrt(0.25 + 0.0625 + 0.25) = 0.75, so at t = 1/2 the weight is 0.5 / 1.75 = 2/7, and
     * P' = P + (Pd - P) 2/7 = (0.5 + 1/7, 0.25 - 4.5/7, -0.5 + 1) = (9/14, -11/28, 1/2). */
    const float p[] = {0.5f, 0.25f, -0.5f};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_PINCH);
    d.name = "pinch";
    d.target[0] = 1.0f, d.target[1] = -2.0f, d.target[2] = 3.0f;
    d.radius = 4.0f;
    float out[3];
    evaluate_one(p, 1, &d, 0.5f, out);
    assert_float_equal(out[0], 9.0 / 14.0, TOL);
    assert_float_equal(out[1], -11.0 / 28.0, TOL);
    assert_float_equal(out[2], 0.5, TOL);
}

static fm_muscle_desc sphincter(float kx, float ky, float kz)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_SPHINCTER);
    d.name = "sphincter";
    d.radius = 4.0f; /* Po = Pd = origin */
    d.gain[0] = kx, d.gain[1] = ky, d.gain[2] = kz;
    return d;
}

static void sphincter_positive_gain_contracts_toward_target(void **state)
{
    (void)state;
    /* d = R / 2, w = 1/2, K = 1, t = 1: P' = P + (Pd - P) / 2 = (1, 0, 0). */
    const float p[] = {2, 0, 0};
    fm_muscle_desc d = sphincter(1, 1, 1);
    float out[3];
    evaluate_one(p, 1, &d, 1.0f, out);
    assert_float_equal(out[0], 1.0, TOL);
    assert_float_equal(out[1], 0.0, TOL);
}

static void sphincter_negative_gain_expands_away_from_target(void **state)
{
    (void)state;
    const float p[] = {2, 0, 0};
    fm_muscle_desc d = sphincter(-1, -1, -1);
    float out[3];
    evaluate_one(p, 1, &d, 1.0f, out);
    assert_float_equal(out[0], 3.0, TOL);
}

static void sphincter_mixed_gain_contracts_one_axis_and_expands_another(void **state)
{
    (void)state;
    /* P = (1, 1, 1), d = sqrt 3; K = (1, -1, 0): x toward Pd, y away, z unchanged. */
    const float p[] = {1, 1, 1};
    fm_muscle_desc d = sphincter(1, -1, 0);
    float out[3];
    evaluate_one(p, 1, &d, 1.0f, out);
    double w = (1.0 + cos(PI * sqrt(3.0) / 4.0)) / 2.0;
    assert_float_equal(out[0], 1.0 - w, TOL);
    assert_float_equal(out[1], 1.0 + w, TOL);
    assert_float_exact(out[2], 1.0f);
}

/* ---- sphincter gain axes ------------------------------------------------------------------ */

static void set_gain_axes(fm_muscle_desc *d, const double rows[9])
{
    for (int i = 0; i < 9; i++)
        d->gain_axes[i] = (float)rows[i];
}

static void sphincter_turned_a_quarter_about_z_acts_as_upright_with_gains_swapped(void **state)
{
    (void)state;
    /* Rows (0, 1, 0), (-1, 0, 0), (0, 0, 1): gain[0] acts along y and gain[1] along x (the sign
     * of a row does not matter), so K (0.6, 0.2, -0.4) on these axes is K (0.2, 0.6, -0.4) on
     * world x, y, z. */
    const float p[] = {2.0f, 0.5f, 0.3f, -1.0f, 1.0f, 0.5f, 0.5f, -1.5f, 1.0f, 0.2f, 0.1f, -0.4f};
    const double axes[9] = {0, 1, 0, -1, 0, 0, 0, 0, 1};
    fm_muscle_desc turned = sphincter(0.6f, 0.2f, -0.4f), upright = sphincter(0.2f, 0.6f, -0.4f);
    const float po[3] = {0.1f, 0.2f, 0.0f}, pd[3] = {0.3f, -0.2f, 0.1f};
    for (int i = 0; i < 3; i++) {
        turned.origin[i] = upright.origin[i] = po[i];
        turned.target[i] = upright.target[i] = pd[i];
    }
    set_gain_axes(&turned, axes);
    float got[12], want[12];
    evaluate_one(p, 4, &turned, 0.75f, got);
    evaluate_one(p, 4, &upright, 0.75f, want);
    for (int i = 0; i < 12; i++)
        assert_near(got[i], want[i], TOL);
    /* By hand for the first point: P' = P + t w K' (Pd - P), w = cos^2(pi d / 2R), R = 4. */
    double d = sqrt(1.9 * 1.9 + 0.3 * 0.3 + 0.3 * 0.3);
    double w = 0.75 * cos(PI * d / 8.0) * cos(PI * d / 8.0);
    const double k[3] = {0.2, 0.6, -0.4};
    for (int i = 0; i < 3; i++)
        assert_near(got[i], p[i] + w * k[i] * ((double)pd[i] - p[i]), TOL);
    /* The layer keeps the axes as given. */
    fm_mesh *mesh = fm_test_points(p, 4);
    fm_muscles *layer = fm_test_layer(mesh, &turned, 1, FM_COMBINE_ADDITIVE);
    fm_muscle_desc b = built(layer, 0);
    for (int i = 0; i < 9; i++)
        assert_float_exact(b.gain_axes[i], axes[i]);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void sphincter_with_one_gain_on_a_diagonal_axis_pulls_only_along_it(void **state)
{
    (void)state;
    /* K = (1, 0, 0) along a_0 = (1, 1, 0) / sqrt 2; Po = Pd = 0; P = (1, 0, 0), d = 1, R = 4:
     * P' = P + w a_0 (a_0 . (Pd - P)) = (1, 0, 0) - (w / 2) (1, 1, 0), w = cos^2(pi / 8). */
    const double c = sqrt(0.5);
    const double axes[9] = {c, c, 0, -c, c, 0, 0, 0, 1};
    fm_muscle_desc d = sphincter(1.0f, 0.0f, 0.0f);
    set_gain_axes(&d, axes);
    const float p[] = {1, 0, 0};
    float out[3];
    evaluate_one(p, 1, &d, 1.0f, out);
    double w = cos(PI / 8.0) * cos(PI / 8.0);
    assert_near(out[0], 1.0 - w / 2.0, TOL);
    assert_near(out[1], -w / 2.0, TOL);
    assert_near(out[2], 0.0, TOL);
}

/* A random rotation matrix (row-major). */
static void random_rotation(uint32_t *seed, double r[9])
{
    double m[3][3];
    fm_test_random_rotation(seed, m);
    memcpy(r, m, sizeof m);
}

static double random_in(uint32_t *seed, double lo, double hi)
{
    return lo + (hi - lo) * fm_test_random(seed);
}

/* r v for a 3-vector (r row-major). */
static void turn(const double r[9], const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = r[3 * i] * v[0] + r[3 * i + 1] * v[1] + r[3 * i + 2] * v[2];
}

#define EQUIVARIANCE_POINTS 64

static void sphincter_displacement_turns_with_the_mesh_and_its_axes(void **state)
{
    (void)state;
    /* A sphincter on random axes over random points, and the same with the points, Po, Pd and
     * the axes' rows all turned by a random R: each displacement turns by R. Positions are
     * floats of magnitude below 1, rounded to their grid (6e-8 apart) when turned and when
     * displaced, so the displacements agree to about 1e-7, not to the bit: within 1e-6 of the
     * largest, which the wide radius and Pd away from Po keep above 0.3. */
    uint32_t seed = 11;
    double worst = 0.0;
    for (int round = 0; round < 20; round++) {
        double rot[9], base[9];
        random_rotation(&seed, rot);
        random_rotation(&seed, base); /* its rows: the untouched muscle's axes */
        float p[3 * EQUIVARIANCE_POINTS], q[3 * EQUIVARIANCE_POINTS];
        for (int v = 0; v < EQUIVARIANCE_POINTS; v++) {
            double a[3], b[3];
            for (int i = 0; i < 3; i++)
                a[i] = random_in(&seed, -0.5, 0.5);
            for (int i = 0; i < 3; i++)
                p[3 * v + i] = (float)a[i], a[i] = p[3 * v + i];
            turn(rot, a, b);
            for (int i = 0; i < 3; i++)
                q[3 * v + i] = (float)b[i];
        }
        fm_muscle_desc m = sphincter(0, 0, 0), mr;
        m.radius = 3.0f;
        double po[3], pd[3], turned[3];
        for (int i = 0; i < 3; i++) {
            double k = random_in(&seed, 0.5, 1.0);
            m.gain[i] = (float)(random_in(&seed, -1.0, 1.0) < 0.0 ? -k : k);
            po[i] = m.origin[i] = (float)random_in(&seed, -0.3, 0.3);
            pd[i] = m.target[i] = (float)(po[i] + random_in(&seed, -0.4, 0.4));
        }
        set_gain_axes(&m, base);
        mr = m;
        turn(rot, po, turned);
        for (int i = 0; i < 3; i++)
            mr.origin[i] = (float)turned[i];
        turn(rot, pd, turned);
        for (int i = 0; i < 3; i++)
            mr.target[i] = (float)turned[i];
        for (int k = 0; k < 3; k++) {
            double row[3] = {base[3 * k], base[3 * k + 1], base[3 * k + 2]};
            turn(rot, row, turned);
            for (int i = 0; i < 3; i++)
                mr.gain_axes[3 * k + i] = (float)turned[i];
        }
        float out[3 * EQUIVARIANCE_POINTS], out_r[3 * EQUIVARIANCE_POINTS];
        evaluate_one(p, EQUIVARIANCE_POINTS, &m, 0.8f, out);
        evaluate_one(q, EQUIVARIANCE_POINTS, &mr, 0.8f, out_r);
        double largest = 0.0, error = 0.0;
        for (int v = 0; v < EQUIVARIANCE_POINTS; v++) {
            double d[3], want[3];
            for (int i = 0; i < 3; i++)
                d[i] = (double)out[3 * v + i] - p[3 * v + i];
            turn(rot, d, want);
            for (int i = 0; i < 3; i++) {
                largest = fmax(largest, fabs(d[i]));
                error = fmax(error, fabs((double)out_r[3 * v + i] - q[3 * v + i] - want[i]));
            }
        }
        assert_above(largest, 0.3); /* the muscle does move the points */
        worst = fmax(worst, error / largest);
    }
    print_message("sphincter equivariance: worst difference %.3g of the largest displacement\n",
                  worst);
    assert_at_most(worst, 1e-6);
}

static void sphincter_gain_axes_are_checked_only_for_sphincters(void **state)
{
    (void)state;
    /* Rows within 1e-4 of orthonormal are accepted as given; any other kind ignores them, but
     * for their being finite, as every float field must be (manual 2.9). */
    const float p[] = {1, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc d = sphincter(1, 1, 1);
    const double nearly[9] = {1.00005, 0, 0, 0.00005, 1, 0, 0, 0, 0.99995};
    set_gain_axes(&d, nearly);
    fm_muscles *layer = fm_test_layer(mesh, &d, 1, FM_COMBINE_SEQUENTIAL);
    fm_muscles_destroy(layer);
    fm_muscle_desc l = linear(2.0f);
    for (int i = 0; i < 9; i++)
        l.gain_axes[i] = 3.0f;
    layer = fm_test_layer(mesh, &l, 1, FM_COMBINE_ADDITIVE);
    assert_float_exact(built(layer, 0).gain_axes[0], 3.0f);
    fm_muscles_destroy(layer);
    l.gain_axes[4] = NAN;
    fm_muscles_desc d2;
    fm_muscles_desc_default(&d2);
    d2.muscles = &l;
    d2.muscle_count = 1;
    layer = (fm_muscles *)(uintptr_t)1;
    fm_error err;
    assert_int_equal(fm_muscles_create(mesh, &d2, &layer, &err), FM_ERR_NOT_FINITE);
    assert_string_equal(err.message,
                        "fm_muscles_create: muscles[0] 'linear': gain_axes is not finite");
    assert_null(layer);
    fm_mesh_destroy(mesh);
}

/* A layer of the two muscles ms over mesh is refused with `code` (in the result and the error),
 * making nothing, with `where` and `says` in the message; case k is named when it is not. */
static void expect_pair_refused(const fm_mesh *mesh, const fm_muscle_desc ms[2], fm_result code,
                                const char *where, const char *says, size_t k)
{
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.muscles = ms;
    d.muscle_count = 2;
    fm_muscles *layer = (fm_muscles *)(uintptr_t)1;
    fm_error err;
    fm_result r = fm_muscles_create(mesh, &d, &layer, &err);
    if (r != code || !strstr(err.message, where) || !strstr(err.message, says))
        print_message("case %zu: got %d '%s'\n", k, (int)r, err.message);
    assert_int_equal(r, code);
    assert_int_equal(err.code, code);
    assert_null(layer);
    assert_non_null(strstr(err.message, where));
    assert_non_null(strstr(err.message, says));
}

static void sphincter_with_bad_gain_axes_is_refused_naming_the_row(void **state)
{
    (void)state;
    const float p[] = {1, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    const double c = cos(0.1), s = sin(0.1);
    static const struct {
        double axes[9];
        fm_result code;
        const char *message;
    } cases[] = {
        {{1, 0, 0, 0, 2, 0, 0, 0, 1},
         FM_ERR_RANGE,
         "gain_axes row 1 (0, 2, 0) must have unit length (got 2)"},
        {{1, 0, 0, 0, 1, 0, 0, 0, 1.0002},
         FM_ERR_RANGE,
         "gain_axes row 2 (0, 0, 1.0002) must have unit length (got 1.0002)"},
        {{1, 0, 0, 0, 1, 0, 0, 0, 0}, FM_ERR_RANGE, "gain_axes row 2 (0, 0, 0)"},
        {{1, 0, 0, 0, 1, 0, 1, 0, 0},
         FM_ERR_RANGE,
         "gain_axes rows 0 and 2 must be orthogonal (dot product 1)"},
        {{1, 0, 0, 0, 1, 0, 0, 0, 1}, FM_ERR_NOT_FINITE, "gain_axes is not finite"},
    };
    for (size_t k = 0; k < COUNT_OF(cases) + 1; k++) {
        fm_muscle_desc ms[2] = {linear(1.0f), sphincter(1, 1, 1)};
        ms[1].name = "ring";
        fm_result code;
        const char *message;
        if (k < COUNT_OF(cases)) {
            set_gain_axes(&ms[1], cases[k].axes);
            code = cases[k].code;
            message = cases[k].message;
        } else {
            /* Rows 1 and 2 turned 0.1 rad apart from each other: units, but 0.1 off square. */
            const double skew[9] = {1, 0, 0, 0, c, s, 0, 0, 1};
            set_gain_axes(&ms[1], skew);
            code = FM_ERR_RANGE;
            message = "gain_axes rows 1 and 2 must be orthogonal";
        }
        if (k == 4)
            ms[1].gain_axes[7] = INFINITY;
        expect_pair_refused(mesh, ms, code, "fm_muscles_create: muscles[1] 'ring': ", message, k);
    }
    fm_mesh_destroy(mesh);
}

/* geoface's activate_muscle, written out in double from facedata/README.md. */
static void waters_expected(const double head[3], const double tail[3], double fs, double fe,
                            double zone_deg, double val, const double p[3], double out[3])
{
    double va[3], vb[3];
    for (int i = 0; i < 3; i++) {
        va[i] = head[i] - tail[i];
        vb[i] = p[i] - tail[i];
        out[i] = p[i];
    }
    double la = sqrt(va[0] * va[0] + va[1] * va[1] + va[2] * va[2]);
    double dist = sqrt(vb[0] * vb[0] + vb[1] * vb[1] + vb[2] * vb[2]);
    double cosa = (va[0] * vb[0] + va[1] * vb[1] + va[2] * vb[2]) / (la * dist);
    double thet = cos(zone_deg * PI / 180.0);
    if (cosa >= thet && dist <= fe) {
        double cosv = val * (1.0 - cosa / thet);
        double r = dist < fs ? 1.0 : cos((dist - fs) / (fe - fs) * PI / 2.0);
        for (int i = 0; i < 3; i++)
            out[i] = p[i] + vb[i] * cosv * r;
    }
}

static void waters_muscle_matches_geoface_formula(void **state)
{
    (void)state;
    const double head[3] = {0, 0, 1}, tail[3] = {0, 0, -1};
    /* In the zone before fall start, in the fall, outside the zone, beyond fall end. */
    const float p[] = {0.1f, 0, 0, 0.3f, 0.2f, 1.5f, 2.0f, 0, -0.5f, 0, 0, 3.5f};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_WATERS);
    d.name = "waters";
    d.origin[2] = 1.0f;
    d.target[2] = -1.0f;
    d.fall_start = 1.2f;
    d.fall_end = 4.0f;
    d.zone_degrees = 40.0f;
    d.max_activation = 2.0f;
    float out[12];
    evaluate_one(p, 4, &d, 1.5f, out);
    for (int v = 0; v < 4; v++) {
        double pp[3] = {p[3 * v], p[3 * v + 1], p[3 * v + 2]}, e[3];
        waters_expected(head, tail, 1.2, 4.0, 40.0, 1.5, pp, e);
        for (int i = 0; i < 3; i++)
            assert_float_equal(out[3 * v + i], e[i], TOL * 4);
    }
    /* The first two points move, the last two do not. */
    assert_float_not_equal(out[2], p[2], 0.0);
    assert_float_not_equal(out[5], p[5], 0.0);
    assert_memory_equal(out + 6, p + 6, 6 * sizeof(float));
}

/* A mesh of n loose points with one vertex group (weights NULL: all 1). */
static fm_mesh *grouped_points(const float *xyz, uint32_t n, const char *group,
                               const uint32_t *members, const float *weights, uint32_t count)
{
    fm_vertex_group_desc g = {group, members, weights, count};
    fm_mesh_desc md;
    fm_mesh_desc_default(&md);
    md.vertex_count = n;
    md.positions = xyz;
    md.groups = &g;
    md.group_count = 1;
    fm_mesh *mesh = NULL;
    assert_int_equal(fm_mesh_create(&md, &mesh, NULL), FM_OK);
    return mesh;
}

static void rotation_turns_group_vertices_by_their_weight(void **state)
{
    (void)state;
    /* About the x axis through the origin, pi/2 per unit: weight 1 turns (0,1,0) to (0,0,1);
     * weight 1/2 turns (0,0,2) by pi/4 to (0, -sqrt 2, sqrt 2); the third is not in the group. */
    const float p[] = {0, 1, 0, 0, 0, 2, 0, 1, 1};
    const uint32_t members[] = {1, 0};
    const float weights[] = {0.5f, 1.0f};
    fm_mesh *mesh = grouped_points(p, 3, "jaw", members, weights, 2);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.name = "jaw_open";
    d.weight_group = "jaw";
    d.angle_per_unit = (float)(PI / 2.0);
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, &d, 1, mode);
        float out[9], t = 1.0f;
        assert_int_equal(fm_muscles_evaluate(layer, &t, 1, out, 12), FM_OK);
        assert_float_equal(out[0], 0.0, TOL);
        assert_float_equal(out[1], 0.0, TOL);
        assert_float_equal(out[2], 1.0, TOL);
        assert_float_equal(out[4], -sqrt(2.0), TOL);
        assert_float_equal(out[5], sqrt(2.0), TOL);
        assert_memory_equal(out + 6, p + 6, 3 * sizeof(float));
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void weight_group_masks_and_scales_a_linear_muscle(void **state)
{
    (void)state;
    /* A linear muscle at the origin, radius 2, pulling by (0, 2, 0). Vertex 0 at the force point
     * has weight 1/2: it moves by 1. Vertex 1 at distance 1 (falloff 1/2) has weight 1: by 1.
     * Vertex 2 at the force point is not in the group: it stays, in both modes. */
    const float p[] = {0, 0, 0, 1, 0, 0, 0, 0, 0};
    const uint32_t members[] = {1, 0};
    const float weights[] = {1.0f, 0.5f};
    fm_mesh *mesh = grouped_points(p, 3, "skin", members, weights, 2);
    fm_muscle_desc d = linear(2.0f);
    d.weight_group = "skin";
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, &d, 1, mode);
        assert_int_equal(influence_of(layer, 0), 2);
        float out[9], t = 1.0f;
        assert_int_equal(fm_muscles_evaluate(layer, &t, 1, out, 12), FM_OK);
        assert_float_equal(out[1], 1.0, TOL);
        assert_float_equal(out[4], 1.0, TOL);
        assert_memory_equal(out + 6, p + 6, 3 * sizeof(float));
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void sequential_group_rotation_turns_vertices_pushed_out_of_its_rest_box(void **state)
{
    (void)state;
    /* Vertex 0 at (0, 0, 1) is the group; its rest box is that single point. A linear muscle
     * first pushes it to (0, 0, 1.5); the rotation (pi/2 about x, weight 1) must still turn it,
     * to (0, -1.5, 0), because the group, not the box derived from it, says what belongs to the
     * rotation (manual 3.2). Vertex 1 is far away and only anchors the mesh. */
    const float p[] = {0, 0, 1, 10, 10, 10};
    const uint32_t members[] = {0};
    fm_mesh *mesh = grouped_points(p, 2, "lid", members, NULL, 1);
    fm_muscle_desc ms[2];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "push";
    ms[0].origin[2] = 1.0f;
    ms[0].target[2] = 1.5f; /* Pd - Po = (0, 0, 0.5): the full pull at Po */
    ms[0].radius = 1.0f;
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_ROTATION);
    ms[1].name = "turn";
    ms[1].weight_group = "lid";
    ms[1].angle_per_unit = (float)(PI / 2.0);
    fm_muscles *layer = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
    const float t[2] = {1.0f, 1.0f};
    float out[6];
    assert_int_equal(fm_muscles_evaluate(layer, t, 2, out, 12), FM_OK);
    assert_float_equal(out[0], 0.0, TOL);
    assert_float_equal(out[1], -1.5, TOL);
    assert_float_equal(out[2], 0.0, TOL);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void waters_muscle_reaches_a_vertex_at_exactly_fall_end(void **state)
{
    (void)state;
    /* Manual 2.7: 0 < D <= fall_end counts. Tail at the origin, head along +x, the vertex at
     * D = 2 = fall_end exactly, on the muscle's axis (inside any zone). */
    const float p[] = {2, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_WATERS);
    d.name = "edge";
    d.origin[0] = 4.0f; /* head */
    d.fall_start = 1.0f;
    d.fall_end = 2.0f;
    fm_muscles *layer = fm_test_layer(mesh, &d, 1, FM_COMBINE_ADDITIVE);
    assert_int_equal(influence_of(layer, 0), 1);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void rotation_lists_only_group_vertices_of_positive_weight(void **state)
{
    (void)state;
    /* A vertex of weight 0 never turns, so of weights 1, 0 and 1/2 only two are listed. */
    const float p[] = {1, 0, 0, 0, 1, 0, 0.3f, 0.7f, 0};
    const uint32_t members[] = {0, 1, 2};
    const float weights[] = {1.0f, 0.0f, 0.5f};
    fm_mesh *mesh = grouped_points(p, 3, "jaw", members, weights, 3);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.name = "jaw_open";
    d.weight_group = "jaw";
    d.axis[0] = 0.0f, d.axis[2] = 1.0f;
    d.angle_per_unit = 1.0f;
    fm_muscles *layer = fm_test_layer(mesh, &d, 1, FM_COMBINE_ADDITIVE);
    assert_int_equal(influence_of(layer, 0), 2);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void rotation_leaves_group_vertices_outside_its_box(void **state)
{
    (void)state;
    /* About z through the origin, 1 radian per unit, both vertices of weight 1, box [-2, 2]^3:
     * (1, 0, 0) turns to (cos 1, sin 1, 0); (3, 0, 0), in the group but not the box, stays. */
    const float p[] = {1, 0, 0, 3, 0, 0};
    const uint32_t members[] = {0, 1};
    fm_mesh *mesh = grouped_points(p, 2, "jaw", members, NULL, 2);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.name = "jaw_open";
    d.weight_group = "jaw";
    d.axis[0] = 0.0f, d.axis[2] = 1.0f;
    d.angle_per_unit = 1.0f;
    d.flags = FM_MUSCLE_HAS_BOX;
    for (int i = 0; i < 3; i++) {
        d.box_min[i] = -2.0f;
        d.box_max[i] = 2.0f;
    }
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, &d, 1, mode);
        float out[6], t = 1.0f;
        assert_int_equal(fm_muscles_evaluate(layer, &t, 1, out, 12), FM_OK);
        assert_float_equal(out[0], cos(1.0), TOL);
        assert_float_equal(out[1], sin(1.0), TOL);
        assert_float_equal(out[2], 0.0, TOL);
        assert_memory_equal(out + 3, p + 3, 3 * sizeof(float));
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void rotation_with_a_pivot_beyond_float_reach_is_refused(void **state)
{
    (void)state;
    /* A turn by 0 at a pivot 3e38 away: v = P - pivot is finite, but the turn sums three of
     * its terms (axis . v), which overflows to infinity and, times 1 - cos 0 = 0, gives NaN.
     * Such a muscle is refused at creation, in either mode; one 1e30 away (v . v would overflow
     * a float, but no term the turn uses does) is kept and leaves the vertices where they are. */
    const float p[] = {1, 0, 0, 0, 1, 0};
    for (int far = 0; far < 2; far++)
        for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
            fm_mesh *mesh = fm_test_points(p, 2);
            fm_muscle_desc d;
            fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
            d.name = "turn";
            d.radius = 2.0f;
            for (int i = 0; i < 3; i++) {
                d.pivot[i] = far ? 3e38f : 1e30f;
                d.axis[i] = 3e38f;
            }
            fm_muscles_desc ld;
            fm_muscles_desc_default(&ld);
            ld.muscles = &d, ld.muscle_count = 1, ld.mode = mode;
            fm_muscles *layer = NULL;
            fm_error err;
            fm_result r = fm_muscles_create(mesh, &ld, &layer, &err);
            if (far) {
                assert_int_equal(r, FM_ERR_RANGE);
                assert_null(layer);
                assert_non_null(strstr(err.message, "pivot"));
            } else {
                assert_int_equal(r, FM_OK);
                float out[6], t = 1.0f;
                assert_int_equal(fm_muscles_evaluate(layer, &t, 1, out, 12), FM_OK);
                for (int i = 0; i < 6; i++)
                    assert_true(isfinite(out[i]));
                fm_muscles_destroy(layer);
            }
            fm_mesh_destroy(mesh);
        }
}

static void sequential_rotation_of_a_vertex_moved_far_is_refused(void **state)
{
    (void)state;
    /* A pinch toward x = 3e38 moves the vertex at the origin by 3e38 / (0 + 1) at t = 1, which
     * a float holds; a rotation by pi after it turns whatever comes, about the origin, by a
     * chord up to twice that: infinity. Sequential mode must refuse the pair; additive mode,
     * where the rotation turns the rest pose, keeps it and evaluates to finite positions. */
    const float p[] = {0, 0, 0, 0.5f, 0, 0};
    fm_muscle_desc d[2];
    fm_muscle_desc_default(&d[0], FM_MUSCLE_PINCH);
    d[0].name = "far";
    d[0].target[0] = 3e38f;
    fm_muscle_desc_default(&d[1], FM_MUSCLE_ROTATION);
    d[1].name = "turn";
    d[1].radius = 2.0f;
    d[1].axis[0] = 0.0f, d[1].axis[2] = 1.0f;
    d[1].angle_per_unit = (float)PI;
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_mesh *mesh = fm_test_points(p, 2);
        fm_muscles_desc ld;
        fm_muscles_desc_default(&ld);
        ld.muscles = d, ld.muscle_count = 2, ld.mode = mode;
        fm_muscles *layer = NULL;
        fm_error err;
        fm_result r = fm_muscles_create(mesh, &ld, &layer, &err);
        if (mode == FM_COMBINE_SEQUENTIAL) {
            assert_int_equal(r, FM_ERR_RANGE);
            assert_null(layer);
        } else {
            assert_int_equal(r, FM_OK);
            float out[6], t[2] = {1.0f, 1.0f};
            assert_int_equal(fm_muscles_evaluate(layer, t, 2, out, 12), FM_OK);
            for (int i = 0; i < 6; i++)
                assert_true(isfinite(out[i]));
            fm_muscles_destroy(layer);
        }
        fm_mesh_destroy(mesh);
    }
}

static void rotation_falloff_weights_by_distance_from_origin(void **state)
{
    (void)state;
    /* Falloff centre (0, 0, 1), R = 2: the vertex at the centre turns fully, one at distance 1
     * turns by w = 1/2 of the angle. */
    const float p[] = {0, 0, 1, 0, 1, 1};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.name = "lid";
    d.origin[2] = 1.0f;
    d.radius = 2.0f;
    d.angle_per_unit = (float)PI;
    float out[6];
    evaluate_one(p, 2, &d, 0.5f, out);
    /* (0,0,1) by pi/2 about x: (0,-1,0). (0,1,1) by pi/4: (0, cos - sin, sin + cos). */
    assert_float_equal(out[1], -1.0, TOL);
    assert_float_equal(out[2], 0.0, TOL);
    double c = cos(PI / 4.0), s = sin(PI / 4.0);
    assert_float_equal(out[4], c - s, TOL);
    assert_float_equal(out[5], s + c, TOL);
}

static void rotation_falloff_leaves_vertices_beyond_its_radius(void **state)
{
    (void)state;
    /* About z through the origin, 1 radian per unit, R = 1 around the origin: (0.5, 0, 0) at
     * d = R/2 turns by w = 1/2 radian; (0.8, 0.8, 0), at d = 1.13 > R but inside the box
     * [-1, 1]^3, is neither turned nor listed (the literal cosine would give it w = 0.04). */
    const float p[] = {0.5f, 0, 0, 0.8f, 0.8f, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.name = "turn";
    d.axis[0] = 0.0f, d.axis[2] = 1.0f;
    d.angle_per_unit = 1.0f;
    float out[6];
    evaluate_one(p, 2, &d, 1.0f, out);
    assert_float_equal(out[0], 0.5 * cos(0.5), TOL);
    assert_float_equal(out[1], 0.5 * sin(0.5), TOL);
    assert_memory_equal(out + 3, p + 3, 3 * sizeof(float));
    fm_mesh *mesh = fm_test_points(p, 2);
    fm_muscles *layer = fm_test_layer(mesh, &d, 1, FM_COMBINE_ADDITIVE);
    assert_int_equal(influence_of(layer, 0), 1);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void rotation_keeps_the_component_along_its_axis(void **state)
{
    (void)state;
    /* A quarter turn about z through the origin takes (1, 0, 2) to (0, 1, 2): z, the
     * component along the axis, stays. The falloff is centred on the point, so w = 1. */
    const float p[] = {1, 0, 2};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.name = "turn";
    d.origin[0] = 1.0f, d.origin[2] = 2.0f;
    d.radius = 10.0f;
    d.axis[0] = 0.0f, d.axis[2] = 1.0f;
    d.angle_per_unit = (float)(PI / 2.0);
    float out[3];
    evaluate_one(p, 1, &d, 1.0f, out);
    assert_float_equal(out[0], 0.0, TOL);
    assert_float_equal(out[1], 1.0, TOL);
    assert_float_equal(out[2], 2.0, TOL);
}

static void one_sided_muscle_moves_only_its_side(void **state)
{
    (void)state;
    const float p[] = {0.5f, 0, 0, -0.5f, 0, 0, 0, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    d.side = FM_SIDE_LEFT; /* x >= 0 */
    float out[9];
    evaluate_one(p, 3, &d, 1.0f, out);
    assert_true(out[1] > 0.0f);                             /* left */
    assert_memory_equal(out + 3, p + 3, 3 * sizeof(float)); /* right */
    assert_float_exact(out[7], 2.0f);                       /* on the plane: included */
    d.side = FM_SIDE_RIGHT;
    evaluate_one(p, 3, &d, 1.0f, out);
    assert_memory_equal(out, p, 3 * sizeof(float));
    assert_true(out[4] > 0.0f);
}

static void one_sided_muscle_splits_at_its_side_plane_which_both_sides_include(void **state)
{
    (void)state;
    /* The plane at x = 1/4: left (x >= 1/4) moves the points at 1/4 and 3/8, right (x <= 1/4)
     * those at 1/8 and 1/4. R = 1 and Pd - Po = (0, 1, 0), so a moved point at d rises by
     * w(d) = (1 + cos(pi d)) / 2; the others stay exactly. */
    const float p[] = {0.125f, 0, 0, 0.25f, 0, 0, 0.375f, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    d.name = "half";
    d.target[1] = 1.0f;
    d.side_plane_x = 0.25f;
    d.side = FM_SIDE_LEFT;
    float out[9];
    evaluate_one(p, 3, &d, 1.0f, out);
    assert_memory_equal(out, p, 3 * sizeof(float));
    assert_float_equal(out[4], (1.0 + cos(PI * 0.25)) / 2.0, TOL);
    assert_float_equal(out[7], (1.0 + cos(PI * 0.375)) / 2.0, TOL);
    d.side = FM_SIDE_RIGHT;
    evaluate_one(p, 3, &d, 1.0f, out);
    assert_float_equal(out[1], (1.0 + cos(PI * 0.125)) / 2.0, TOL);
    assert_float_equal(out[4], (1.0 + cos(PI * 0.25)) / 2.0, TOL);
    assert_memory_equal(out + 6, p + 6, 3 * sizeof(float));
}

static void activation_is_clamped_to_its_range(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    d.min_activation = -0.5f;
    d.max_activation = 0.25f;
    float out[3];
    evaluate_one(p, 1, &d, 7.0f, out);
    assert_float_exact(out[1], 0.5f); /* 0.25 * 2 */
    evaluate_one(p, 1, &d, -3.0f, out);
    assert_float_exact(out[1], -1.0f); /* -0.5 * 2 */
}

static void layer_accepts_a_fixed_activation_and_a_flat_box(void **state)
{
    (void)state;
    /* min_activation == max_activation and box_min.z == box_max.z are the edges of the valid
     * ranges, not errors. Any activation is then 0.5, and the point, inside the flat box and
     * at the force point (w = 1), moves by (Pd - Po) 0.5 = (0, 1, 0), exactly. */
    const float p[] = {0, 0, 0};
    fm_muscle_desc d = linear(4.0f);
    d.min_activation = d.max_activation = 0.5f;
    d.flags = FM_MUSCLE_HAS_BOX;
    d.box_min[0] = d.box_min[1] = -1.0f;
    d.box_max[0] = d.box_max[1] = 1.0f; /* z: [0, 0] */
    float out[3];
    for (int sign = -1; sign <= 1; sign += 2) {
        evaluate_one(p, 1, &d, 3.0f * (float)sign, out);
        assert_float_exact(out[0], 0.0f);
        assert_float_exact(out[1], 1.0f);
        assert_float_exact(out[2], 0.0f);
    }
}

static void layer_reports_names_influence_and_built_desc(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0, 1, 0, 0, 9, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 3);
    fm_muscle_desc ms[2];
    ms[0] = linear(2.0f);
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_ROTATION);
    ms[1].name = "turn";
    ms[1].axis[0] = 0.0f, ms[1].axis[1] = 3.0f, ms[1].axis[2] = 4.0f;
    ms[1].radius = 20.0f;
    fm_muscles *layer = fm_test_layer(mesh, ms, 2, FM_COMBINE_ADDITIVE);
    fm_muscles_info info = fm_test_muscles_info(layer);
    assert_int_equal(info.struct_size, sizeof info);
    assert_int_equal(info.muscle_count, 2);
    assert_ptr_equal(info.mesh, mesh);
    assert_int_equal(info.mode, FM_COMBINE_ADDITIVE);
    assert_int_equal(info.reserved, 0);
    assert_string_equal(built(layer, 1).name, "turn");
    uint32_t idx = 99;
    assert_int_equal(fm_muscles_find(layer, "turn", &idx), FM_OK);
    assert_int_equal(idx, 1);
    assert_int_equal(fm_muscles_find(layer, "nope", &idx), FM_ERR_NOT_FOUND);
    assert_int_equal(influence_of(layer, 0), 2); /* d = 0 and 1 < R = 2 */
    assert_int_equal(influence_of(layer, 1), 3);
    assert_int_equal(info.pair_count, 5);
    fm_muscle_desc got = built(layer, 0);
    assert_int_equal(got.struct_size, sizeof got);
    assert_int_equal(got.flags & FM_MUSCLE_HAS_BOX, FM_MUSCLE_HAS_BOX);
    assert_float_exact(got.box_min[0], -2.0f); /* the sphere's box */
    assert_float_exact(got.box_max[2], 2.0f);
    assert_string_equal(got.name, "linear");
    got = built(layer, 1);
    assert_float_equal(got.axis[1], 0.6, TOL);
    assert_float_equal(got.axis[2], 0.8, TOL);
    /* Past the last muscle, or without a place to write, nothing is written. */
    uint32_t count = 77;
    assert_int_equal(fm_muscles_get_muscle(layer, 2, &got, &count), FM_ERR_INDEX_RANGE);
    assert_int_equal(count, 77);
    assert_int_equal(fm_muscles_get_muscle(layer, 0, NULL, &count), FM_ERR_INVALID_ARG);
    assert_int_equal(count, 77);
    assert_int_equal(fm_muscles_get_muscle(NULL, 0, &got, &count), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_get_info(layer, NULL), FM_ERR_INVALID_ARG);
    fm_muscles_destroy(layer);
    fm_muscles_destroy(NULL);
    fm_mesh_destroy(mesh);
}

static void waters_default_box_is_centred_on_the_tail(void **state)
{
    (void)state;
    /* A Waters muscle reaches fall_end from its tail (target), not its head (origin): with the
     * head at (3, 0, 0), the tail at 0 and fall_end 1 the box is [-1, 1]^3, exactly, and holds
     * (0.5, 0.1, 0), 0.51 from the tail and 11 degrees off the axis (zone 45). */
    const float p[] = {0.5f, 0.1f, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_WATERS);
    d.name = "waters";
    d.origin[0] = 3.0f;
    d.fall_start = 0.5f;
    d.fall_end = 1.0f;
    fm_muscles *layer = fm_test_layer(mesh, &d, 1, FM_COMBINE_ADDITIVE);
    fm_muscle_desc got = built(layer, 0);
    for (int i = 0; i < 3; i++) {
        assert_float_exact(got.box_min[i], -1.0f);
        assert_float_exact(got.box_max[i], 1.0f);
    }
    assert_int_equal(influence_of(layer, 0), 1);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

/* ---- rejections ------------------------------------------------------------------------- */

typedef void (*breaker)(fm_muscle_desc *d);

static void bad_radius(fm_muscle_desc *d) { d->radius = 0.0f; }
static void bad_nan_origin(fm_muscle_desc *d) { d->origin[1] = NAN; }
static void bad_inf_gain(fm_muscle_desc *d) { d->gain[2] = INFINITY; }
static void bad_kind(fm_muscle_desc *d) { d->kind = 17; }
static void bad_side(fm_muscle_desc *d) { d->side = 5; }
static void bad_flags(fm_muscle_desc *d) { d->flags = 0x80; }
static void bad_size(fm_muscle_desc *d) { d->struct_size = 4; }
static void bad_name(fm_muscle_desc *d) { d->name = ""; }
static void bad_range(fm_muscle_desc *d) { d->min_activation = 2.0f; }
static void bad_box(fm_muscle_desc *d)
{
    d->flags = FM_MUSCLE_HAS_BOX;
    d->box_min[1] = 1.0f;
    d->box_max[1] = -1.0f;
}
static void bad_fall(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_WATERS;
    d->fall_start = 2.0f;
    d->fall_end = 1.0f;
}
static void bad_zone(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_WATERS;
    d->zone_degrees = 90.0f;
}
static void bad_waters_length(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_WATERS;
    memcpy(d->target, d->origin, sizeof d->target);
}
static void bad_waters_tiny(fm_muscle_desc *d)
{
    /* Distinct points, but |head - tail| underflows to 0 in float. */
    d->kind = FM_MUSCLE_WATERS;
    d->origin[0] = 1e-23f, d->origin[1] = d->origin[2] = 0.0f;
    d->target[0] = d->target[1] = d->target[2] = 0.0f;
}
static void bad_huge_angle(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_ROTATION;
    d->angle_per_unit = 1e30f;
    d->max_activation = 1e10f;
}
static void bad_huge_move(fm_muscle_desc *d)
{
    d->target[1] = 3e38f; /* (Pd - Po) t with t up to 2 overflows */
    d->max_activation = 2.0f;
}
/* A sphincter whose point of attraction is at a vertex moves it by 0, but its formula takes
 * activation x gain first: -3.75 x -1.7e38 overflows to infinity, and infinity x 0 is NaN. */
static void bad_huge_sphincter_gain(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_SPHINCTER;
    d->target[0] = d->target[1] = d->target[2] = 0.0f;
    d->radius = 2.7e-20f;
    d->gain[0] = -1.7e38f;
    d->min_activation = d->max_activation = -3.75f;
}
/* The same gain over an activation range below 1: every motion it makes fits a float, but its
 * motion at activation 1, which the layer computes when it is built, does not. */
static void bad_huge_sphincter_at_one(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_SPHINCTER;
    d->target[0] = 0.40625f;
    d->target[1] = 2.8125f;
    d->target[2] = -2.5f;
    d->gain[2] = 1.7e38f;
    d->min_activation = 0.0625f;
    d->max_activation = 0.09375f;
}
/* A Waters muscle's activation is divided by the cosine of its zone, tiny near 90 degrees. */
static void bad_waters_activation_over_zone(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_WATERS;
    d->target[0] = 1.0f; /* the tail, apart from the head at the origin */
    d->fall_start = 0.0f;
    d->fall_end = 1e-30f;
    d->zone_degrees = 89.99999f;
    d->max_activation = 3e38f;
}
static void bad_axis(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_ROTATION;
    d->axis[0] = d->axis[1] = d->axis[2] = 0.0f;
}
static void bad_group(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_ROTATION;
    d->weight_group = "no_such_group";
}
/* Just past the edges of the valid ranges. */
static void bad_kind_after_last(fm_muscle_desc *d) { d->kind = FM_MUSCLE_SHAPE + 1; }
static void bad_side_before_first(fm_muscle_desc *d) { d->side = FM_SIDE_BOTH - 1; }
static void bad_flags_next_bit(fm_muscle_desc *d) { d->flags = FM_MUSCLE_HAS_BOX << 1; }
static void bad_nan_side_plane(fm_muscle_desc *d) { d->side_plane_x = NAN; }
static void bad_rotation_radius(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_ROTATION; /* no weight group: the falloff needs R > 0 */
    d->radius = 0.0f;
}
static void bad_box_by_one_ulp(fm_muscle_desc *d)
{
    d->flags = FM_MUSCLE_HAS_BOX;
    d->box_max[0] = 0.0f;
    d->box_min[0] = nextafterf(0.0f, 1.0f);
}
static void bad_negative_fall_start(fm_muscle_desc *d)
{
    d->kind = FM_MUSCLE_WATERS;
    d->fall_start = -0.5f;
}
static void bad_waters_huge(fm_muscle_desc *d)
{
    /* Finite points, but |head - tail| = 6e38 overflows in float. */
    d->kind = FM_MUSCLE_WATERS;
    d->origin[0] = 3e38f;
    d->target[0] = -3e38f;
}

static void layer_rejects_each_bad_muscle_with_its_code(void **state)
{
    (void)state;
    static const struct {
        breaker fn;
        fm_result code;
        const char *says;
    } cases[] = {
        {bad_radius, FM_ERR_RANGE, "radius"},
        {bad_nan_origin, FM_ERR_NOT_FINITE, "origin"},
        {bad_inf_gain, FM_ERR_NOT_FINITE, "gain"},
        {bad_kind, FM_ERR_INVALID_ARG, "kind"},
        {bad_side, FM_ERR_INVALID_ARG, "side"},
        {bad_flags, FM_ERR_INVALID_ARG, "flags"},
        {bad_size, FM_ERR_INVALID_ARG, "struct_size"},
        {bad_name, FM_ERR_INVALID_ARG, "name"},
        {bad_range, FM_ERR_RANGE, "min_activation"},
        {bad_box, FM_ERR_RANGE, "box_min.y"},
        {bad_fall, FM_ERR_RANGE, "fall_end"},
        {bad_zone, FM_ERR_RANGE, "zone_degrees"},
        {bad_waters_length, FM_ERR_RANGE, "coincide"},
        {bad_waters_tiny, FM_ERR_RANGE, "too close"},
        {bad_huge_angle, FM_ERR_RANGE, "overflows"},
        {bad_huge_move, FM_ERR_RANGE, "farther than a float"},
        {bad_huge_sphincter_gain, FM_ERR_RANGE, "gain 1.7e+38 times activation 3.75 overflows"},
        {bad_waters_activation_over_zone, FM_ERR_RANGE, "over the cosine of the zone"},
        {bad_huge_sphincter_at_one, FM_ERR_RANGE, "at activation 1"},
        {bad_axis, FM_ERR_RANGE, "axis"},
        {bad_group, FM_ERR_NOT_FOUND, "no_such_group"},
        {bad_kind_after_last, FM_ERR_INVALID_ARG, "kind"},
        {bad_side_before_first, FM_ERR_INVALID_ARG, "side"},
        {bad_flags_next_bit, FM_ERR_INVALID_ARG, "flags"},
        {bad_nan_side_plane, FM_ERR_NOT_FINITE, "side_plane_x"},
        {bad_rotation_radius, FM_ERR_RANGE, "radius"},
        {bad_box_by_one_ulp, FM_ERR_RANGE, "box_min.x"},
        {bad_negative_fall_start, FM_ERR_RANGE, "fall_start"},
        {bad_waters_huge, FM_ERR_RANGE, "too far apart"},
    };
    const float p[] = {0, 0, 0, 1, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 2);
    for (size_t c = 0; c < COUNT_OF(cases); c++) {
        fm_muscle_desc ms[2];
        ms[0] = linear(2.0f);
        ms[0].name = "good";
        ms[1] = linear(2.0f);
        ms[1].name = "second";
        cases[c].fn(&ms[1]);
        expect_pair_refused(mesh, ms, cases[c].code, "muscles[1]", cases[c].says, c);
    }
    fm_mesh_destroy(mesh);
}

static void layer_rejects_muscles_that_together_could_leave_the_float_range(void **state)
{
    (void)state;
    /* Each muscle alone can move a point by 2e38 < FLT_MAX (3.4e38) and is accepted; the two
     * together could move one by 4e38, which no float holds. */
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2] = {linear(1.0f), linear(1.0f)};
    ms[0].name = "a";
    ms[1].name = "b";
    ms[0].target[1] = ms[1].target[1] = 2e38f;
    fm_muscles_destroy(fm_test_layer(mesh, &ms[0], 1, FM_COMBINE_ADDITIVE));
    fm_muscles_destroy(fm_test_layer(mesh, &ms[1], 1, FM_COMBINE_ADDITIVE));
    expect_pair_refused(mesh, ms, FM_ERR_RANGE, "fm_muscles_create: ", "together", 0);
    fm_mesh_destroy(mesh);
}

static void layer_rejects_duplicate_names_and_bad_layer_desc(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[3] = {linear(1.0f), linear(2.0f), linear(3.0f)};
    ms[0].name = "a";
    ms[1].name = "b";
    ms[2].name = "a";
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.muscles = ms;
    d.muscle_count = 3;
    fm_muscles *layer = NULL;
    fm_error err;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "muscles[0] and muscles[2]"));
    assert_null(layer);
    d.muscle_count = 2;
    d.mode = 9;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_INVALID_ARG);
    d.mode = FM_COMBINE_ADDITIVE;
    d.muscles = NULL;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "desc->muscles is NULL"));
    d.muscles = ms;
    d.struct_size = 3;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "struct_size is 3"));
    fm_muscles_desc_default(&d);
    assert_int_equal(fm_muscles_create(NULL, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_create(mesh, &d, NULL, NULL), FM_ERR_INVALID_ARG);
    /* An empty layer is valid: every frame is the rest pose. */
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_OK);
    float out[3];
    assert_int_equal(fm_muscles_evaluate(layer, NULL, 0, out, 12), FM_OK);
    assert_memory_equal(out, p, sizeof p);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void layer_messages_name_the_function_and_the_muscle(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2] = {linear(1.0f), linear(0.0f)};
    ms[1].name = "second";
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.muscles = ms;
    d.muscle_count = 2;
    fm_muscles *layer = NULL;
    fm_error err;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_RANGE);
    assert_string_equal(err.message,
                        "fm_muscles_create: muscles[1] 'second': radius must be > 0 (got 0)");
    d.mode = 9;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_string_equal(err.message, "fm_muscles_create: desc->mode 9 is not an fm_combine_mode");
    assert_int_equal(fm_muscles_create(NULL, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_string_equal(err.message, "fm_muscles_create: mesh must not be NULL");
    assert_null(layer);
    fm_mesh_destroy(mesh);
}

/* ---- descriptors of other sizes ---------------------------------------------------------- */

static void null_layer_desc_builds_an_empty_additive_layer(void **state)
{
    (void)state;
    const float p[] = {0.5f, -1.0f, 2.0f};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscles *layer = NULL;
    fm_error err;
    assert_int_equal(fm_muscles_create(mesh, NULL, &layer, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    fm_muscles_info info = fm_test_muscles_info(layer);
    assert_int_equal(info.muscle_count, 0);
    assert_int_equal(info.mode, FM_COMBINE_ADDITIVE);
    assert_ptr_equal(info.mesh, mesh);
    assert_int_equal(info.pair_count, 0);
    float out[3];
    assert_int_equal(fm_muscles_evaluate(layer, NULL, 0, out, sizeof out), FM_OK);
    assert_memory_equal(out, p, sizeof p);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void truncated_layer_desc_takes_defaults_past_its_size(void **state)
{
    (void)state;
    /* A program whose fm_muscles_desc ended before `allocator` sets struct_size to its offset:
     * the allocator given here, which fails its first allocation, lies past that and must not
     * be used. One whose descriptor ended before `muscles` gets a layer with no muscles in the
     * mode it gave, whatever the bytes after its size hold. */
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc m = linear(2.0f);
    fm_test_alloc failing;
    fm_test_alloc_init(&failing, 1);
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.mode = FM_COMBINE_SEQUENTIAL;
    d.muscles = &m;
    d.muscle_count = 1;
    d.allocator = &failing.hooks;
    fm_muscles *layer = NULL;
    fm_error err;
    /* With its full size the allocator is used, and fails. */
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_OUT_OF_MEMORY);
    assert_int_equal(failing.calls, 1);

    fm_test_alloc_init(&failing, 1);
    d.struct_size = (uint32_t)offsetof(fm_muscles_desc, allocator);
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_OK);
    assert_int_equal(failing.calls, 0);
    assert_int_equal(d.struct_size, offsetof(fm_muscles_desc, allocator)); /* not written */
    fm_muscles_info info = fm_test_muscles_info(layer);
    assert_int_equal(info.muscle_count, 1);
    assert_int_equal(info.mode, FM_COMBINE_SEQUENTIAL);
    fm_muscles_destroy(layer);

    d.struct_size = (uint32_t)offsetof(fm_muscles_desc, muscles);
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_OK);
    assert_int_equal(failing.calls, 0);
    info = fm_test_muscles_info(layer);
    assert_int_equal(info.muscle_count, 0);
    assert_int_equal(info.mode, FM_COMBINE_SEQUENTIAL);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

/* The size of an fm_muscle_desc of a header that ended before box_min. */
#define SHORT_MUSCLE ((uint32_t)offsetof(fm_muscle_desc, box_min))

static void truncated_muscle_elements_take_their_kinds_defaults(void **state)
{
    (void)state;
    /* Elements of a program whose fm_muscle_desc ended before box_min: struct_size and the
     * array's stride are that size, and every field from box_min on (box, activation range,
     * side) takes fm_muscle_desc_default's value for the element's own kind. The bytes after
     * the last element are 0xff (NaN as floats): reading past an element would be rejected
     * or show in the results. */
    const float p[] = {-0.5f, 0, 0, 0.5f, 0.25f, 0};
    fm_mesh *mesh = fm_test_points(p, 2);
    fm_muscle_desc full[2];
    full[0] = linear(2.0f);
    fm_muscle_desc_default(&full[1], FM_MUSCLE_WATERS);
    full[1].name = "waters";
    full[1].origin[0] = 2.0f; /* head; the tail at the origin */
    full[1].fall_start = 0.5f;
    full[1].fall_end = 1.5f;
    unsigned char *elements = malloc(2 * SHORT_MUSCLE + sizeof(fm_muscle_desc));
    assert_non_null(elements);
    memset(elements, 0xff, 2 * SHORT_MUSCLE + sizeof(fm_muscle_desc));
    for (int i = 0; i < 2; i++) {
        fm_muscle_desc e = full[i];
        e.struct_size = SHORT_MUSCLE;
        memcpy(elements + i * SHORT_MUSCLE, &e, SHORT_MUSCLE);
    }
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.muscles = (const fm_muscle_desc *)(const void *)elements;
    d.muscle_count = 2;
    fm_muscles *layer = NULL;
    fm_error err;
    fm_result r = fm_muscles_create(mesh, &d, &layer, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);

    for (uint32_t i = 0; i < 2; i++) {
        fm_muscle_desc got = built(layer, i), want;
        fm_muscle_desc_default(&want, full[i].kind);
        assert_int_equal(got.struct_size, sizeof got);
        assert_int_equal(got.kind, full[i].kind);
        assert_string_equal(got.name, full[i].name);
        assert_float_exact(got.origin[0], full[i].origin[0]);
        assert_float_exact(got.fall_end, full[i].fall_end);
        assert_float_exact(got.min_activation, want.min_activation);
        assert_float_exact(got.max_activation, want.max_activation);
        assert_int_equal(got.side, want.side);
        assert_float_exact(got.side_plane_x, want.side_plane_x);
    }
    /* The same frames as the full descriptors, whose tails hold those defaults. */
    fm_muscles *reference = fm_test_layer(mesh, full, 2, FM_COMBINE_ADDITIVE);
    const float a[2] = {3.0f, 0.5f}; /* the first is clamped to the default maximum, 1 */
    float got[6], want[6];
    assert_int_equal(fm_muscles_evaluate(layer, a, 2, got, 12), FM_OK);
    assert_int_equal(fm_muscles_evaluate(reference, a, 2, want, 12), FM_OK);
    assert_memory_equal(got, want, sizeof got);
    /* Vertex 0, 0.5 from the linear muscle's force point (R = 2) and outside the Waters
     * muscle's zone, rises by (Pd - Po) w = 2 cos^2(pi / 8) at the clamped activation 1. */
    double lift = 2.0 * cos(PI / 8.0) * cos(PI / 8.0);
    assert_float_equal(got[1], lift, TOL);
    fm_muscles_destroy(reference);
    fm_muscles_destroy(layer);
    free(elements);
    fm_mesh_destroy(mesh);
}

static void muscle_elements_of_different_sizes_are_rejected(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2] = {linear(1.0f), linear(2.0f)};
    ms[1].name = "second";
    ms[1].struct_size = SHORT_MUSCLE;
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.muscles = ms;
    d.muscle_count = 2;
    fm_muscles *layer = (fm_muscles *)(uintptr_t)1;
    fm_error err;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_null(layer);
    char expected[128];
    snprintf(expected, sizeof expected,
             "fm_muscles_create: desc->muscles[1].struct_size is %u, but desc->muscles[0]'s is %u",
             (unsigned)SHORT_MUSCLE, (unsigned)sizeof ms[0]);
    assert_non_null(strstr(err.message, expected));
    /* A size that is not a whole number of pointers cannot be an array's stride. */
    ms[1].struct_size = ms[0].struct_size = (uint32_t)sizeof ms[0] - 4;
    assert_int_equal(fm_muscles_create(mesh, &d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "desc->muscles[0].struct_size"));
    fm_mesh_destroy(mesh);
}

/* Descriptors from a newer header: one more field after everything this library knows. */
typedef struct newer_layer_desc {
    fm_muscles_desc d;
    uint64_t newer;
} newer_layer_desc;

typedef struct newer_muscle_desc {
    fm_muscle_desc d;
    uint64_t newer;
} newer_muscle_desc;

static void larger_descs_are_read_only_when_their_unknown_bytes_are_zero(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    newer_muscle_desc ms[2];
    memset(ms, 0, sizeof ms);
    ms[0].d = linear(1.0f);
    ms[0].d.name = "a";
    ms[1].d = linear(1.0f);
    ms[1].d.name = "b";
    ms[0].d.struct_size = ms[1].d.struct_size = (uint32_t)sizeof ms[0];
    newer_layer_desc ld;
    memset(&ld, 0, sizeof ld);
    fm_muscles_desc_default(&ld.d);
    ld.d.struct_size = (uint32_t)sizeof ld;
    ld.d.muscles = &ms[0].d;
    ld.d.muscle_count = 2;
    fm_muscles *layer = NULL;
    fm_error err;
    /* Zero where this library knows no field: read, with the elements at their own stride. */
    assert_int_equal(fm_muscles_create(mesh, &ld.d, &layer, &err), FM_OK);
    assert_string_equal(built(layer, 1).name, "b");
    fm_muscles_destroy(layer);

    ld.newer = 1;
    layer = (fm_muscles *)(uintptr_t)1;
    assert_int_equal(fm_muscles_create(mesh, &ld.d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_null(layer);
    assert_non_null(strstr(err.message, "fm_muscles_create: desc sets byte"));
    assert_non_null(strstr(err.message, "newer header"));

    ld.newer = 0;
    ms[1].newer = 0x100;
    assert_int_equal(fm_muscles_create(mesh, &ld.d, &layer, &err), FM_ERR_INVALID_ARG);
    assert_null(layer);
    assert_non_null(strstr(err.message, "fm_muscles_create: desc->muscles[1] sets byte"));
    fm_mesh_destroy(mesh);
}

static void queries_write_nothing_past_a_small_struct_size(void **state)
{
    (void)state;
    const float p[] = {0, 0, 0, 1, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 2);
    fm_muscle_desc ms[2] = {linear(2.0f), linear(0.5f)};
    ms[1].name = "small";
    fm_muscles *layer = fm_test_layer(mesh, ms, 2, FM_COMBINE_ADDITIVE);

    /* An fm_muscles_info that ended after muscle_count. */
    const size_t info_size = offsetof(fm_muscles_info, mode);
    fm_muscles_info info;
    memset(&info, 0xab, sizeof info);
    info.struct_size = (uint32_t)info_size;
    assert_int_equal(fm_muscles_get_info(layer, &info), FM_OK);
    assert_int_equal(info.struct_size, info_size);
    assert_int_equal(info.muscle_count, 2);
    unsigned char untouched[sizeof info];
    memset(untouched, 0xab, sizeof untouched);
    assert_memory_equal((unsigned char *)&info + info_size, untouched, sizeof info - info_size);
    info.struct_size = 3;
    assert_int_equal(fm_muscles_get_info(layer, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(info.muscle_count, 2);

    /* An fm_muscle_desc that ended after name. */
    const size_t desc_size = offsetof(fm_muscle_desc, flags);
    fm_muscle_desc got;
    memset(&got, 0xcd, sizeof got);
    got.struct_size = (uint32_t)desc_size;
    uint32_t count = 0;
    assert_int_equal(fm_muscles_get_muscle(layer, 1, &got, &count), FM_OK);
    assert_int_equal(got.struct_size, desc_size);
    assert_int_equal(got.kind, FM_MUSCLE_LINEAR);
    assert_string_equal(got.name, "small");
    assert_int_equal(count, 1);
    unsigned char cd[sizeof got];
    memset(cd, 0xcd, sizeof cd);
    assert_memory_equal((unsigned char *)&got + desc_size, cd, sizeof got - desc_size);
    got.struct_size = 0;
    count = 77;
    assert_int_equal(fm_muscles_get_muscle(layer, 1, &got, &count), FM_ERR_INVALID_ARG);
    assert_int_equal(count, 77);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void layer_create_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(8, 0.5f);
    fm_muscle_desc ms[2] = {linear(1.5f), linear(1.0f)};
    ms[1].name = "other";
    fm_test_alloc ta;
    fm_muscles *layer = NULL;
    for (long n = 1;; n++) {
        fm_test_alloc_init(&ta, n);
        fm_muscles_desc d;
        fm_muscles_desc_default(&d);
        d.muscles = ms;
        d.muscle_count = 2;
        d.allocator = &ta.hooks;
        fm_error err;
        fm_result r = fm_muscles_create(mesh, &d, &layer, &err);
        if (r == FM_OK)
            break;
        assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
        assert_null(layer);
        assert_int_equal(ta.live_blocks, 0);
        assert_in_range(n, 1, 99);
    }
    fm_muscles_destroy(layer);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
    fm_mesh_destroy(mesh);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(linear_muscle_moves_half_at_half_radius),
        cmocka_unit_test(linear_muscle_moves_fully_at_force_point),
        cmocka_unit_test(linear_muscle_weight_follows_the_cosine),
        cmocka_unit_test(linear_muscle_does_not_move_at_or_beyond_radius),
        cmocka_unit_test(linear_influence_excludes_vertices_at_exactly_the_radius),
        cmocka_unit_test(sequential_formulas_leave_points_carried_beyond_their_radius),
        cmocka_unit_test(linear_muscle_does_not_move_outside_its_box),
        cmocka_unit_test(pinch_muscle_moves_toward_target_by_inverse_distance),
        cmocka_unit_test(pinch_muscle_moves_each_axis_toward_the_target),
        cmocka_unit_test(sphincter_positive_gain_contracts_toward_target),
        cmocka_unit_test(sphincter_negative_gain_expands_away_from_target),
        cmocka_unit_test(sphincter_mixed_gain_contracts_one_axis_and_expands_another),
        cmocka_unit_test(sphincter_turned_a_quarter_about_z_acts_as_upright_with_gains_swapped),
        cmocka_unit_test(sphincter_with_one_gain_on_a_diagonal_axis_pulls_only_along_it),
        cmocka_unit_test(sphincter_displacement_turns_with_the_mesh_and_its_axes),
        cmocka_unit_test(sphincter_gain_axes_are_checked_only_for_sphincters),
        cmocka_unit_test(sphincter_with_bad_gain_axes_is_refused_naming_the_row),
        cmocka_unit_test(waters_muscle_matches_geoface_formula),
        cmocka_unit_test(rotation_turns_group_vertices_by_their_weight),
        cmocka_unit_test(weight_group_masks_and_scales_a_linear_muscle),
        cmocka_unit_test(sequential_group_rotation_turns_vertices_pushed_out_of_its_rest_box),
        cmocka_unit_test(waters_muscle_reaches_a_vertex_at_exactly_fall_end),
        cmocka_unit_test(rotation_lists_only_group_vertices_of_positive_weight),
        cmocka_unit_test(rotation_leaves_group_vertices_outside_its_box),
        cmocka_unit_test(rotation_with_a_pivot_beyond_float_reach_is_refused),
        cmocka_unit_test(sequential_rotation_of_a_vertex_moved_far_is_refused),
        cmocka_unit_test(rotation_falloff_weights_by_distance_from_origin),
        cmocka_unit_test(rotation_falloff_leaves_vertices_beyond_its_radius),
        cmocka_unit_test(rotation_keeps_the_component_along_its_axis),
        cmocka_unit_test(one_sided_muscle_moves_only_its_side),
        cmocka_unit_test(one_sided_muscle_splits_at_its_side_plane_which_both_sides_include),
        cmocka_unit_test(activation_is_clamped_to_its_range),
        cmocka_unit_test(layer_accepts_a_fixed_activation_and_a_flat_box),
        cmocka_unit_test(layer_reports_names_influence_and_built_desc),
        cmocka_unit_test(waters_default_box_is_centred_on_the_tail),
        cmocka_unit_test(layer_rejects_each_bad_muscle_with_its_code),
        cmocka_unit_test(layer_rejects_muscles_that_together_could_leave_the_float_range),
        cmocka_unit_test(layer_rejects_duplicate_names_and_bad_layer_desc),
        cmocka_unit_test(layer_messages_name_the_function_and_the_muscle),
        cmocka_unit_test(null_layer_desc_builds_an_empty_additive_layer),
        cmocka_unit_test(truncated_layer_desc_takes_defaults_past_its_size),
        cmocka_unit_test(truncated_muscle_elements_take_their_kinds_defaults),
        cmocka_unit_test(muscle_elements_of_different_sizes_are_rejected),
        cmocka_unit_test(larger_descs_are_read_only_when_their_unknown_bytes_are_zero),
        cmocka_unit_test(queries_write_nothing_past_a_small_struct_size),
        cmocka_unit_test(layer_create_fails_cleanly_when_allocation_fails),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
