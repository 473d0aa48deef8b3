/* The solver (lib/rig/solve.c, the header's "Solving" section). Two kinds of expectations:
 *  - tiny rigs built here (five loose points, shape and linear muscles, additive), whose
 *    answers are worked out by hand from E(x) of the header: one unknown gives
 *    x = (d.r - S sparsity) / (S (1 + regularization)) with S = sum w |d|^2 and r = t - rest,
 *    two give 2x2 normal equations solved by Cramer's rule here, in double;
 *  - the default rig, whose answers are checked by another route through the API: the values
 *    found, posed through a face, must give back the targets they were solved from.
 * Tolerances: the tiny rigs' answers are values near 1 from a handful of floats of size 1;
 * float targets and results round at 1e-7 and an iterative solve may stop a little short,
 * so 1e-5 (they hold to 1e-6 today, on every kernel's rounding). Distances on the default
 * rig are stated relative to its eye distance (fm_rig_get_report's scale, 0.064 mesh
 * units); values recovered there (activations, unique weights) are asked to 1e-4, ten times
 * what they hold to today. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* Answers of the tiny rigs (see above). */
#define TINY_TOL 1e-5

/* ---- tiny rigs ------------------------------------------------------------------------------ */

/* Five loose points, not on one plane. */
static const float POINTS[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1};

/* Shape A moves vertices 1 and 2, shape B vertices 2 and 3 (vertex 2 is shared):
 * |dA|^2 = 5 + 5 = 10, |dB|^2 = 5 + 1 = 6, dA.dB = (0, -1, 2).(2, 0, 1) = 2. */
static const uint32_t A_V[2] = {1, 2};
static const float A_O[6] = {1, 2, 0, 0, -1, 2};
static const uint32_t B_V[2] = {2, 3};
static const float B_O[6] = {2, 0, 1, 0, 1, 0};

typedef struct tiny {
    fm_mesh *mesh;
    fm_muscles *layer;
    fm_rig *rig;
} tiny;

static fm_muscle_desc shape(const char *name, uint32_t n, const uint32_t *v, const float *o)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_SHAPE);
    d.name = name;
    d.shape_count = n;
    d.shape_vertices = v;
    d.shape_offsets = o;
    return d;
}

/* A linear muscle at the origin pulling along +x, R = 1.5: vertex 0 (d = 0) moves by t,
 * vertices 1, 2, 3 (d = 1) by t (1 + cos(pi / 1.5)) / 2 = t / 4, vertex 4 (d = sqrt 3) not. */
static fm_muscle_desc linear(void)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    d.name = "lin";
    d.target[0] = 1.0f;
    d.radius = 1.5f;
    return d;
}

/* A rig over POINTS with the muscles and one action unit per muscle, named as the muscle,
 * each with channel weight `au_weight`. */
static void tiny_open(tiny *t, const fm_muscle_desc *muscles, uint32_t n, int32_t mode,
                      float au_weight)
{
    t->mesh = fm_test_points(POINTS, 5);
    t->layer = fm_test_layer(t->mesh, muscles, n, mode);
    fm_action_unit_desc units[8];
    assert_true(n <= COUNT_OF(units));
    for (uint32_t i = 0; i < n; i++)
        units[i] = fm_test_action_unit(muscles[i].name, &muscles[i].name, &au_weight, 1);
    t->rig = fm_test_rig(t->layer, units, n);
}

static void tiny_close(tiny *t)
{
    fm_rig_destroy(t->rig);
    fm_muscles_destroy(t->layer);
    fm_mesh_destroy(t->mesh);
}

/* The shape rig: A, or A and B. */
static void tiny_shapes(tiny *t, uint32_t n)
{
    fm_muscle_desc ms[2] = {shape("A", 2, A_V, A_O), shape("B", 2, B_V, B_O)};
    tiny_open(t, ms, n, FM_COMBINE_ADDITIVE, 1.0f);
}

/* A solver descriptor with no regularisation: the plain least-squares answer. */
static fm_solver_desc plain_desc(int32_t space)
{
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.space = space;
    d.regularization = 0.0f;
    d.sparsity = 0.0f;
    return d;
}

static fm_solver *make_solver(const fm_rig *rig, const fm_solver_desc *d)
{
    fm_solver *s = NULL;
    fm_error err;
    fm_result r = fm_solver_create(rig, d, &s, &err);
    if (r != FM_OK)
        fail_msg("fm_solver_create returned %d: %s", (int)r, err.message);
    assert_non_null(s);
    return s;
}

static fm_solver_info info_of(const fm_solver *s)
{
    fm_solver_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(fm_solver_get_info(s, &info), FM_OK);
    return info;
}

static fm_solve_report new_report(void)
{
    fm_solve_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    return rep;
}

/* Solves packed targets into out (count values), failing the test on an error. */
static fm_solve_report solve(fm_solver *s, const float *targets, const float *initial, float *out,
                             uint32_t count)
{
    fm_solve_report rep = new_report();
    assert_int_equal(fm_solver_solve(s, targets, 12, initial, out, count, &rep), FM_OK);
    return rep;
}

/* Targets over all five points: rest + residual r. */
static void targets_from(const float r[15], float t[15])
{
    for (int i = 0; i < 15; i++)
        t[i] = POINTS[i] + r[i];
}

/* A residual not along either shape: solutions are true least-squares ones, not exact fits. */
static const float R1[15] = {0.2f, 0, 0, 0.5f, 0.5f, 0.3f, 0.1f, -0.4f, 0.6f, 0, 0, 0, 0, 0, 0};

/* Offsets of the listed vertices stacked into a residual over the five points, times k. */
static void along(const uint32_t *v, const float *o, uint32_t n, double k, float r[15])
{
    for (uint32_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++)
            r[3 * v[i] + c] += (float)(k * o[3 * i + c]);
}

/* sum_i w_i d_i . r_i and sum_i w_i |d_i|^2 over a shape's vertices (w NULL: all 1). */
static double dot_dr(const uint32_t *v, const float *o, uint32_t n, const float *r, const float *w)
{
    double s = 0;
    for (uint32_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++)
            s += (w ? w[v[i]] : 1.0) * (double)o[3 * i + c] * r[3 * v[i] + c];
    return s;
}

static double dot_dd(const uint32_t *v, const float *o, uint32_t n, const float *w)
{
    double s = 0;
    for (uint32_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++)
            s += (w ? w[v[i]] : 1.0) * (double)o[3 * i + c] * o[3 * i + c];
    return s;
}

/* ---- one unknown ---------------------------------------------------------------------------- */

static void one_shape_unconstrained_answer_is_d_dot_r_over_d_dot_d(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 1);
    for (int32_t space = FM_SOLVE_ACTION_UNITS; space <= FM_SOLVE_MUSCLES; space++) {
        fm_solver_desc d = plain_desc(space);
        fm_solver *s = make_solver(t.rig, &d);
        fm_solver_info info = info_of(s);
        assert_int_equal(info.unknown_count, 1);
        assert_int_equal(info.vertex_count, 5); /* vertex_count 0: every vertex */
        assert_int_equal(info.space, space);
        float tg[15], x = -1;
        targets_from(R1, tg);
        fm_solve_report rep = solve(s, tg, NULL, &x, 1);
        /* d.r = (1, 2, 0).(0.5, 0.5, 0.3) + (0, -1, 2).(0.1, -0.4, 0.6) = 1.5 + 1.6 = 3.1. */
        assert_near(dot_dr(A_V, A_O, 2, R1, NULL), 3.1, 1e-6);
        assert_near(x, 3.1 / 10.0, TINY_TOL);
        /* Shapes are linear: one linearisation finds the minimum ("in one step"). */
        assert_int_equal(rep.iterations, 1);
        fm_solver_destroy(s);
    }
    tiny_close(&t);
}

static void regularization_divides_by_one_plus_it(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 1);
    float tg[15];
    targets_from(R1, tg);
    const float regs[3] = {1e-4f, 0.5f, 3.0f};
    for (int k = 0; k < 3; k++) {
        fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
        d.regularization = regs[k];
        fm_solver *s = make_solver(t.rig, &d);
        float x;
        solve(s, tg, NULL, &x, 1);
        /* S = d.d for a single unknown: x = d.r / (d.d (1 + regularization)). */
        assert_near(x, 3.1 / (10.0 * (1.0 + regs[k])), TINY_TOL);
        fm_solver_destroy(s);
    }
    tiny_close(&t);
}

static void sparsity_shifts_a_positive_value_by_s_times_sparsity(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 1);
    float tg[15];
    targets_from(R1, tg);
    const float reg[3] = {0.0f, 0.0f, 0.5f}, sp[3] = {0.05f, 0.2f, 0.05f};
    for (int k = 0; k < 3; k++) {
        fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
        d.regularization = reg[k];
        d.sparsity = sp[k];
        fm_solver *s = make_solver(t.rig, &d);
        float x;
        solve(s, tg, NULL, &x, 1);
        /* dE/dx = 2 (S x - d.r) + 2 S (reg x + sparsity) = 0 for x > 0, S = 10. */
        assert_near(x, (3.1 - 10.0 * sp[k]) / (10.0 * (1.0 + reg[k])), TINY_TOL);
        fm_solver_destroy(s);
    }
    /* Once S sparsity exceeds d.r (10 * 0.4 > 3.1) the value is 0 exactly (the |x| kink). */
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    d.sparsity = 0.4f;
    fm_solver *s = make_solver(t.rig, &d);
    float x = -1;
    solve(s, tg, NULL, &x, 1);
    assert_float_exact(x, 0.0f);
    fm_solver_destroy(s);
    tiny_close(&t);
}

static void weights_scale_each_vertex_and_s(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 1);
    float tg[15];
    targets_from(R1, tg);
    const float w[5] = {1.0f, 2.0f, 0.5f, 3.0f, 1.0f};
    for (int k = 0; k < 2; k++) {
        const float reg = k ? 0.25f : 0.0f;
        fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
        d.weights = w;
        d.regularization = reg;
        fm_solver *s = make_solver(t.rig, &d);
        float x;
        solve(s, tg, NULL, &x, 1);
        /* With weights S = sum w |d|^2 = 2 * 5 + 0.5 * 5 = 12.5 and
         * sum w d.r = 2 * 1.5 + 0.5 * 1.6 = 3.8. */
        double S = dot_dd(A_V, A_O, 2, w), b = dot_dr(A_V, A_O, 2, R1, w);
        assert_near(S, 12.5, 1e-9);
        assert_near(b, 3.8, 1e-6);
        assert_near(x, b / (S * (1.0 + reg)), TINY_TOL);
        fm_solver_destroy(s);
    }
    tiny_close(&t);
}

static void a_weight_of_zero_ignores_its_vertex(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 1);
    float tg[15];
    targets_from(R1, tg);
    /* Vertex 1's target thrown far off: with weight 0 it must not count, so the answer is
     * the one from vertex 2 alone: (0, -1, 2).(0.1, -0.4, 0.6) / 5 = 1.6 / 5. */
    tg[3] += 50.0f;
    tg[4] -= 30.0f;
    const float w[5] = {1, 0, 1, 1, 1};
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    d.weights = w;
    fm_solver *s = make_solver(t.rig, &d);
    float x;
    fm_solve_report rep = solve(s, tg, NULL, &x, 1);
    assert_near(x, 1.6 / 5.0, TINY_TOL);
    /* max_error is over vertices of weight above 0 only: vertex 1's 58 units are not in it. */
    assert_below(rep.max_error, 1.0);
    fm_solver_destroy(s);

    /* The same as listing only the other vertices. */
    const uint32_t v[4] = {0, 2, 3, 4};
    float sub[12];
    for (int i = 0; i < 4; i++)
        memcpy(sub + 3 * i, tg + 3 * v[i], 12);
    d = plain_desc(FM_SOLVE_ACTION_UNITS);
    d.vertex_count = 4;
    d.vertices = v;
    s = make_solver(t.rig, &d);
    float y;
    solve(s, sub, NULL, &y, 1);
    assert_near(y, x, TINY_TOL);
    fm_solver_destroy(s);
    tiny_close(&t);
}

static void the_order_of_the_vertices_does_not_matter(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    float tg[15];
    targets_from(R1, tg);
    const uint32_t order[2][4] = {{1, 2, 3, 4}, {3, 4, 1, 2}};
    float got[2][2];
    for (int k = 0; k < 2; k++) {
        float sub[12];
        for (int i = 0; i < 4; i++)
            memcpy(sub + 3 * i, tg + 3 * order[k][i], 12);
        fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
        d.regularization = 0.1f;
        d.vertex_count = 4;
        d.vertices = order[k];
        fm_solver *s = make_solver(t.rig, &d);
        assert_int_equal(info_of(s).vertex_count, 4);
        solve(s, sub, NULL, got[k], 2);
        fm_solver_destroy(s);
    }
    assert_near(got[1][0], got[0][0], TINY_TOL);
    assert_near(got[1][1], got[0][1], TINY_TOL);
    assert_above(got[0][0], 0.1); /* an answer that means something */
    tiny_close(&t);
}

static void bounds_clamp_the_answer(void **state)
{
    (void)state;
    fm_muscle_desc m = shape("A", 2, A_V, A_O);
    m.max_activation = 2.0f;
    tiny t;
    tiny_open(&t, &m, 1, FM_COMBINE_ADDITIVE, 1.0f);
    struct {
        int32_t space;
        double along; /* the target: rest + along * dA */
        int custom;   /* 1: upper 0.4; 2: lower 0.3 */
        double want;
    } cases[] = {
        {FM_SOLVE_ACTION_UNITS, 1.5, 0, 1.0}, /* an action unit stops at 1 */
        {FM_SOLVE_MUSCLES, 1.5, 0, 1.5},      /* a muscle's range is [0, 2] here */
        {FM_SOLVE_MUSCLES, 2.5, 0, 2.0},
        {FM_SOLVE_ACTION_UNITS, -0.5, 0, 0.0}, /* below the lower bound 0 */
        {FM_SOLVE_ACTION_UNITS, 0.7, 1, 0.4},
        {FM_SOLVE_ACTION_UNITS, 0.1, 2, 0.3},
        {FM_SOLVE_ACTION_UNITS, 0.35, 1, 0.35}, /* inside the custom bounds: untouched */
    };
    const float lower[1] = {0.3f}, upper[1] = {0.4f};
    for (size_t k = 0; k < COUNT_OF(cases); k++) {
        fm_solver_desc d = plain_desc(cases[k].space);
        if (cases[k].custom == 1)
            d.upper = upper;
        if (cases[k].custom == 2)
            d.lower = lower;
        fm_solver *s = make_solver(t.rig, &d);
        float r[15] = {0}, tg[15], x = -1;
        along(A_V, A_O, 2, cases[k].along, r);
        targets_from(r, tg);
        solve(s, tg, NULL, &x, 1);
        if (fabs(x - cases[k].want) > TINY_TOL)
            fail_msg("case %zu: expected %g, got %.9g", k, cases[k].want, x);
        fm_solver_destroy(s);
    }
    tiny_close(&t);
}

static void an_action_units_channel_weight_scales_its_motion(void **state)
{
    (void)state;
    fm_muscle_desc m = shape("A", 2, A_V, A_O);
    tiny t;
    tiny_open(&t, &m, 1, FM_COMBINE_ADDITIVE, 0.5f);
    /* The unit's motion is 0.5 dA: the target 0.2 dA needs the unit at 0.4, while the
     * muscle itself (MUSCLES space) is at 0.2. */
    float r[15] = {0}, tg[15], x;
    along(A_V, A_O, 2, 0.2, r);
    targets_from(r, tg);
    for (int32_t space = FM_SOLVE_ACTION_UNITS; space <= FM_SOLVE_MUSCLES; space++) {
        fm_solver_desc d = plain_desc(space);
        fm_solver *s = make_solver(t.rig, &d);
        fm_solve_report rep = solve(s, tg, NULL, &x, 1);
        assert_near(x, space == FM_SOLVE_ACTION_UNITS ? 0.4 : 0.2, TINY_TOL);
        assert_near(rep.rms_error, 0.0, 1e-6); /* an exact fit */
        fm_solver_destroy(s);
    }
    tiny_close(&t);
}

static void a_linear_muscle_solves_with_its_falloff(void **state)
{
    (void)state;
    fm_muscle_desc m = linear();
    tiny t;
    tiny_open(&t, &m, 1, FM_COMBINE_ADDITIVE, 1.0f);
    /* Its motion, worked out from formula 2: (1, 0, 0) at vertex 0 and w(1) (1, 0, 0) at
     * vertices 1 to 3, w(1) = (1 + cos(pi / 1.5)) / 2 = 1/4. */
    const double w1 = (1.0 + cos(PI / 1.5)) / 2.0;
    assert_near(w1, 0.25, 1e-12);
    /* Targets: vertex 0 pushed 0.6 along x and off in y; the others 0.1 along x. */
    float r[15] = {0.6f, 0.3f, 0, 0.1f, 0, 0, 0.1f, 0, 0, 0.1f, 0, 0, 0, 0, 0}, tg[15], x;
    targets_from(r, tg);
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    fm_solver *s = make_solver(t.rig, &d);
    fm_solve_report rep = solve(s, tg, NULL, &x, 1);
    double dr = 0.6 + 3 * w1 * 0.1, dd = 1.0 + 3 * w1 * w1;
    assert_near(x, dr / dd, TINY_TOL);
    /* rms_error of the answer, from its definition: the y push of 0.3 cannot be met. */
    double e2 = 0.3 * 0.3 + (0.6 - x) * (0.6 - x) + 3 * (0.1 - w1 * x) * (0.1 - w1 * x);
    assert_near(rep.rms_error, sqrt(e2 / 5.0), 1e-6);
    assert_near(rep.rest_rms_error, sqrt((0.36 + 0.09 + 3 * 0.01) / 5.0), 1e-6);
    fm_solver_destroy(s);
    tiny_close(&t);
}

/* ---- two unknowns --------------------------------------------------------------------------- */

/* The 2x2 system [[a, c], [c, b]] x = (p, q) by Cramer's rule. */
static void cramer(double a, double b, double c, double p, double q, double x[2])
{
    double det = a * b - c * c;
    x[0] = (p * b - c * q) / det;
    x[1] = (a * q - c * p) / det;
}

static void two_overlapping_shapes_solve_their_normal_equations(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    /* r: v1 (0.4, 0.6, 0.1), v2 (0.9, -0.2, 0.8), v3 (0.05, 0.5, 0):
     * dA.r = 1.6 + 1.8 = 3.4, dB.r = 2.6 + 0.5 = 3.1. */
    const float r[15] = {0, 0, 0, 0.4f, 0.6f, 0.1f, 0.9f, -0.2f, 0.8f, 0.05f, 0.5f, 0, 0, 0, 0};
    double pa = dot_dr(A_V, A_O, 2, r, NULL), pb = dot_dr(B_V, B_O, 2, r, NULL);
    assert_near(pa, 3.4, 1e-6);
    assert_near(pb, 3.1, 1e-6);
    float tg[15];
    targets_from(r, tg);
    struct {
        float reg, sp;
    } cases[] = {{0, 0}, {0.25f, 0}, {0.25f, 0.05f}, {0, 0.1f}};
    for (size_t k = 0; k < COUNT_OF(cases); k++) {
        fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
        d.regularization = cases[k].reg;
        d.sparsity = cases[k].sp;
        fm_solver *s = make_solver(t.rig, &d);
        float x[2];
        solve(s, tg, NULL, x, 2);
        /* S is the mean of sum w |d_c|^2 over the two unknowns: (10 + 6) / 2 = 8. Setting
         * the gradient to 0 (both values positive): (N + 8 reg I) x = b - 8 sparsity. */
        const double S = 8.0;
        double want[2];
        cramer(10 + S * cases[k].reg, 6 + S * cases[k].reg, 2, pa - S * cases[k].sp,
               pb - S * cases[k].sp, want);
        assert_true(want[0] > 0 && want[1] > 0 && want[0] < 1 && want[1] < 1);
        if (fabs(x[0] - want[0]) > TINY_TOL || fabs(x[1] - want[1]) > TINY_TOL)
            fail_msg("case %zu (reg %g, sparsity %g): expected (%.7g, %.7g), got (%.7g, %.7g)", k,
                     cases[k].reg, cases[k].sp, want[0], want[1], x[0], x[1]);
        fm_solver_destroy(s);
    }
    /* Unregularised: 56 xA = 3.4 * 6 - 2 * 3.1, 56 xB = 10 * 3.1 - 2 * 3.4. */
    double hand[2];
    cramer(10, 6, 2, 3.4, 3.1, hand);
    assert_near(hand[0], 14.2 / 56.0, 1e-12);
    assert_near(hand[1], 24.2 / 56.0, 1e-12);
    tiny_close(&t);
}

static void an_active_bound_leaves_the_other_unknown_its_own_best(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    /* r = 0.5 dA - 0.3 dB: unconstrained (0.5, -0.3), so B stops at 0 and A takes
     * dA.r / dA.dA = (0.5 * 10 - 0.3 * 2) / 10 = 0.44. Optimal: the gradient along B there,
     * 2 * 0.44 - dB.r = 0.88 - (1 - 1.8) > 0, points out of the box. */
    float r[15] = {0}, tg[15], x[2];
    along(A_V, A_O, 2, 0.5, r);
    along(B_V, B_O, 2, -0.3, r);
    targets_from(r, tg);
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    fm_solver *s = make_solver(t.rig, &d);
    solve(s, tg, NULL, x, 2);
    assert_near(x[0], 0.44, TINY_TOL);
    assert_float_exact(x[1], 0.0f);
    fm_solver_destroy(s);
    tiny_close(&t);
}

static void an_unknown_that_moves_no_target_is_zero_and_not_in_s(void **state)
{
    (void)state;
    /* Shape C moves only vertex 4, which is not a target: it has no motion there, solves to
     * 0, and S stays dA.dA (the mean is over the unknowns that move a target). */
    static const uint32_t c_v[1] = {4};
    static const float c_o[3] = {5, 5, 5};
    fm_muscle_desc ms[2] = {shape("A", 2, A_V, A_O), shape("C", 1, c_v, c_o)};
    tiny t;
    tiny_open(&t, ms, 2, FM_COMBINE_ADDITIVE, 1.0f);
    const uint32_t v[4] = {0, 1, 2, 3};
    float tg[12];
    for (int i = 0; i < 12; i++)
        tg[i] = POINTS[i] + R1[i];
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    d.regularization = 0.5f;
    d.vertex_count = 4;
    d.vertices = v;
    fm_solver *s = make_solver(t.rig, &d);
    float x[2] = {-1, -1};
    solve(s, tg, NULL, x, 2);
    assert_near(x[0], 3.1 / (10.0 * 1.5), TINY_TOL);
    assert_float_exact(x[1], 0.0f);
    fm_solver_destroy(s);
    tiny_close(&t);
}

/* ---- the default rig ------------------------------------------------------------------------ */

typedef struct rig_fixture {
    fm_rig *rig;
    const fm_muscles *layer;
    uint32_t n, units, muscles;
    float *rest;
    uint32_t *mirror;
    double eye; /* the eye distance */
} rig_fixture;

static rig_fixture g;

static int rig_setup(void **state)
{
    (void)state;
    if (fm_rig_create_default(NULL, &g.rig, NULL) != FM_OK)
        return -1;
    fm_rig_info ri = fm_test_rig_info(g.rig);
    g.layer = ri.muscles;
    g.n = ri.vertex_count;
    g.units = ri.action_unit_count;
    g.muscles = ri.muscle_count;
    g.rest = fm_test_positions(ri.mesh);
    g.mirror = fm_test_mirror_map(ri.mesh, g.rest);
    fm_rig_report rep;
    memset(&rep, 0, sizeof rep);
    rep.struct_size = sizeof rep;
    if (fm_rig_get_report(g.rig, &rep) != FM_OK)
        return -1;
    g.eye = rep.scale;
    return 0;
}

static int rig_teardown(void **state)
{
    (void)state;
    free(g.mirror);
    free(g.rest);
    fm_rig_destroy(g.rig);
    return 0;
}

/* The rms and largest distance between two packed position sets of g.n vertices. */
static double rms_between(const float *a, const float *b)
{
    double s = 0;
    for (size_t i = 0; i < 3 * (size_t)g.n; i++)
        s += ((double)a[i] - b[i]) * ((double)a[i] - b[i]);
    return sqrt(s / g.n);
}

static double max_between(const float *a, const float *b)
{
    double m = 0;
    for (uint32_t v = 0; v < g.n; v++) {
        double s = 0;
        for (int c = 0; c < 3; c++) {
            double e = (double)a[3 * v + c] - b[3 * v + c];
            s += e * e;
        }
        m = fmax(m, sqrt(s));
    }
    return m;
}

/* The positions (malloc'd) a face over g.rig makes from values of a space. */
static float *pose_of(int32_t space, const float *values)
{
    fm_face *face = fm_test_face(g.rig, NULL, NULL);
    fm_error err;
    fm_result r = FM_ERR_INVALID_ARG;
    if (space == FM_SOLVE_ACTION_UNITS)
        r = fm_face_set_action_units(face, values, g.units, &err);
    else if (space == FM_SOLVE_MUSCLES)
        r = fm_face_set_muscles(face, values, g.muscles, &err);
    else if (space == FM_SOLVE_ARKIT)
        r = fm_face_set_arkit(face, values, FM_ARKIT_SHAPE_COUNT, &err);
    if (r != FM_OK)
        fail_msg("setting the solved values: %s", err.message);
    float *p = fm_test_evaluate(face);
    fm_face_destroy(face);
    return p;
}

/* The positions of action units by name, each at its value (n of them). */
static float *pose_units(const char *const *names, const float *values, uint32_t n)
{
    fm_face *face = fm_test_face(g.rig, NULL, NULL);
    fm_error err;
    for (uint32_t i = 0; i < n; i++)
        if (fm_face_set_action_unit(face, names[i], values[i], &err) != FM_OK)
            fail_msg("%s", err.message);
    float *p = fm_test_evaluate(face);
    fm_face_destroy(face);
    return p;
}

static uint32_t unit_index(const char *name)
{
    uint32_t i = UINT32_MAX;
    assert_int_equal(fm_rig_find_action_unit(g.rig, name, &i), FM_OK);
    return i;
}

static uint32_t unknowns_of(int32_t space)
{
    return space == FM_SOLVE_ACTION_UNITS ? g.units
           : space == FM_SOLVE_MUSCLES    ? g.muscles
                                          : FM_ARKIT_SHAPE_COUNT;
}

/* Solves targets over every vertex of g.rig in `space` with d's factors; the values in a
 * malloc'd array, the report in *rep; checks that posing the values gives the targets back
 * within `fit` eye distances (rms) and that the report's rms_error is what it says. */
static float *solve_and_check(const fm_solver_desc *d, const float *targets, double fit,
                              fm_solve_report *rep)
{
    uint32_t count = unknowns_of(d->space);
    fm_solver *s = make_solver(g.rig, d);
    assert_int_equal(info_of(s).unknown_count, count);
    float *x = malloc(count * sizeof *x);
    assert_non_null(x);
    *rep = solve(s, targets, NULL, x, count);
    fm_solver_destroy(s);
    float *p = pose_of(d->space, x);
    double rms = rms_between(p, targets);
    if (rms > fit * g.eye)
        fail_msg("the solved values pose with rms %.3g eye distances from the targets (at most "
                 "%.3g); reported %.3g after %u iterations",
                 rms / g.eye, fit, rep->rms_error / g.eye, rep->iterations);
    /* rms_error is the rms of p - t, weights 1 (to 1e-6 eye distances of float noise). */
    assert_near(rep->rms_error, rms, 1e-6 * g.eye + 1e-3 * rms);
    double max = max_between(p, targets);
    assert_near(rep->max_error, max, 1e-6 * g.eye + 1e-3 * max);
    assert_near(rep->rest_rms_error, rms_between(g.rest, targets), 1e-6 * g.eye);
    /* E(x) <= E(0) at the minimum, and the fit is part of E: never worse than rest. */
    assert_at_most(rep->rms_error, rep->rest_rms_error);
    free(p);
    return x;
}

static void rest_targets_solve_to_zeros(void **state)
{
    (void)state;
    for (int32_t space = 0; space <= FM_SOLVE_ARKIT; space++) {
        fm_solver_desc d;
        fm_solver_desc_default(&d);
        d.space = space;
        fm_solve_report rep;
        float *x = solve_and_check(&d, g.rest, 0.0, &rep);
        for (uint32_t i = 0; i < unknowns_of(space); i++)
            assert_float_exact(x[i], 0.0f);
        assert_float_exact(rep.rms_error, 0.0f);
        assert_float_exact(rep.max_error, 0.0f);
        assert_float_exact(rep.rest_rms_error, 0.0f);
        free(x);
    }
}

static void displacement_units_are_reproduced(void **state)
{
    (void)state;
    const char *names[2] = {"AU12", "AU1"};
    const float values[2] = {0.6f, 0.3f};
    float *tg = pose_units(names, values, 2);
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    fm_solve_report rep;
    float *x = solve_and_check(&d, tg, 1e-4, &rep);
    assert_above(rep.rest_rms_error, 1e-3 * g.eye);           /* there was something to fit */
    assert_true(rep.iterations >= 1 && rep.iterations <= 30); /* max_iterations 0: 30 */
    /* AU12 and AU12L with AU12R make the same motion, so the values are not unique: the
     * muscles they drive are. zygomatic_major_l and _r at 0.6, frontalis_inner_l, _r at 0.3. */
    float *acts = malloc(g.muscles * sizeof *acts);
    fm_face *face = fm_test_face(g.rig, NULL, NULL);
    assert_int_equal(fm_face_set_action_units(face, x, g.units, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(face, acts, g.muscles), FM_OK);
    const char *m[4] = {"zygomatic_major_l", "zygomatic_major_r", "frontalis_inner_l",
                        "frontalis_inner_r"};
    const double want[4] = {0.6, 0.6, 0.3, 0.3};
    for (int k = 0; k < 4; k++) {
        uint32_t i;
        assert_int_equal(fm_muscles_find(g.layer, m[k], &i), FM_OK);
        if (fabs(acts[i] - want[k]) > 1e-4)
            fail_msg("%s: expected %g, got %.6g", m[k], want[k], acts[i]);
    }
    fm_face_destroy(face);
    free(acts);
    free(x);
    free(tg);
}

static void rotations_converge_over_several_iterations(void **state)
{
    (void)state;
    const char *names[3] = {"AU27", "AU45L", "AU12R"};
    const float values[3] = {0.4f, 0.7f, 0.5f};
    float *tg = pose_units(names, values, 3);
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    fm_solve_report rep;
    float *x = solve_and_check(&d, tg, 1e-4, &rep);
    assert_above(rep.iterations, 1); /* the rotations were linearised more than once */
    assert_at_most(rep.iterations, 30);
    /* The jaw and the left lid are driven by one muscle each (AU26/AU27 and the AU43/45/46
     * family share them), so check the muscles: jaw 0.4, eyelid_upper_l 0.7. */
    float *acts = malloc(g.muscles * sizeof *acts);
    fm_face *face = fm_test_face(g.rig, NULL, NULL);
    assert_int_equal(fm_face_set_action_units(face, x, g.units, NULL), FM_OK);
    assert_int_equal(fm_face_get_activations(face, acts, g.muscles), FM_OK);
    uint32_t jaw, lid;
    assert_int_equal(fm_muscles_find(g.layer, "jaw", &jaw), FM_OK);
    assert_int_equal(fm_muscles_find(g.layer, "eyelid_upper_l", &lid), FM_OK);
    assert_near(acts[jaw], 0.4, 1e-4);
    assert_near(acts[lid], 0.7, 1e-4);
    fm_face_destroy(face);
    free(acts);

    /* One linearisation only: stops there, better than rest but not at the answer. */
    d.max_iterations = 1;
    fm_solver *s = make_solver(g.rig, &d);
    float *y = malloc(g.units * sizeof *y);
    fm_solve_report one = solve(s, tg, NULL, y, g.units);
    assert_int_equal(one.iterations, 1);
    assert_below(one.rms_error, one.rest_rms_error);
    assert_at_most(rep.rms_error, one.rms_error);
    fm_solver_destroy(s);
    free(y);
    free(x);
    free(tg);
}

static void muscle_space_recovers_the_activations(void **state)
{
    (void)state;
    float *want = calloc(g.muscles, sizeof *want);
    const char *m[6] = {
        "zygomatic_major_l", "frontalis_outer_r", "orbicularis_oris", "mentalis", "jaw",
        "eyelid_upper_r"};
    const float v[6] = {0.8f, 0.4f, 0.3f, 0.5f, 0.25f, 0.6f};
    for (int k = 0; k < 6; k++) {
        uint32_t i;
        assert_int_equal(fm_muscles_find(g.layer, m[k], &i), FM_OK);
        want[i] = v[k];
    }
    float *tg = malloc(3 * (size_t)g.n * sizeof *tg);
    assert_int_equal(fm_muscles_evaluate(g.layer, want, g.muscles, tg, 12), FM_OK);
    fm_solver_desc d = plain_desc(FM_SOLVE_MUSCLES);
    fm_solve_report rep;
    float *x = solve_and_check(&d, tg, 1e-4, &rep);
    for (uint32_t i = 0; i < g.muscles; i++)
        if (fabs(x[i] - want[i]) > 1e-4)
            fail_msg("muscle %u: expected %g, got %.6g", i, want[i], x[i]);
    free(x);
    free(tg);
    free(want);
}

static void arkit_space_reproduces_a_baked_shape(void **state)
{
    (void)state;
    const char *shapes[2] = {"jawOpen", "mouthSmileLeft"};
    for (int k = 0; k < 3; k++) {
        float w[FM_ARKIT_SHAPE_COUNT] = {0};
        uint32_t a = 0, b = 0;
        assert_int_equal(fm_arkit_find_shape(shapes[0], &a), FM_OK);
        assert_int_equal(fm_arkit_find_shape(shapes[1], &b), FM_OK);
        if (k != 1)
            w[a] = 1.0f; /* 0: jawOpen; 1: mouthSmileLeft; 2: both */
        if (k != 0)
            w[b] = 1.0f;
        float *tg = pose_of(FM_SOLVE_ARKIT, w);
        fm_solver_desc d = plain_desc(FM_SOLVE_ARKIT);
        fm_solve_report rep;
        float *x = solve_and_check(&d, tg, 1e-4, &rep);
        /* Each is the only shape that drives its muscle alone (jaw; zygomatic_major_l, which
         * cheekSquintLeft drives only with orbicularis_oculi_l), so the weights come back. */
        assert_near(x[a], w[a], 1e-4);
        assert_near(x[b], w[b], 1e-4);
        /* Shapes the default rig cannot make (no motion) solve to 0. */
        const char *none[4] = {"eyeLookUpLeft", "tongueOut", "cheekPuff", "jawLeft"};
        for (int j = 0; j < 4; j++) {
            uint32_t i;
            assert_int_equal(fm_arkit_find_shape(none[j], &i), FM_OK);
            assert_float_exact(x[i], 0.0f);
        }
        free(x);
        free(tg);
    }
}

static void every_arkit_shape_solves_back(void **state)
{
    (void)state;
    /* The ARKit table's check: bake each shape at weight 1, solve it back in ARKit space.
     * Unregularised, every shape is reproduced (worst measured 4e-8 eye distances, the
     * float noise of the rotations; 1e-5 leaves room). The weights are not asked back: some
     * shapes are sums of others on this rig (mouthClose = mouthPressLeft + Right, mouthFunnel
     * of pucker, lower-down and upper-up). */
    for (uint32_t k = 0; k < FM_ARKIT_SHAPE_COUNT; k++) {
        float w[FM_ARKIT_SHAPE_COUNT] = {0};
        w[k] = 1.0f;
        float *tg = pose_of(FM_SOLVE_ARKIT, w);
        fm_solver_desc d = plain_desc(FM_SOLVE_ARKIT);
        fm_solve_report rep;
        float *x = solve_and_check(&d, tg, 1e-5, &rep);
        if (rep.rest_rms_error == 0.0f) {
            /* A shape that moves nothing here: nothing to fit, every weight 0. */
            for (uint32_t i = 0; i < FM_ARKIT_SHAPE_COUNT; i++)
                assert_float_exact(x[i], 0.0f);
        }
        free(x);
        free(tg);
    }
}

/* The index of the mirror image of action unit i: L and R swapped in its name. */
static uint32_t mirror_unit(uint32_t i)
{
    fm_action_unit_desc d;
    fm_action_unit_desc_default(&d);
    assert_int_equal(fm_rig_get_action_unit(g.rig, i, &d), FM_OK);
    char name[32];
    size_t n = strlen(d.name);
    assert_true(n > 0 && n < sizeof name);
    memcpy(name, d.name, n + 1);
    if (name[n - 1] == 'L')
        name[n - 1] = 'R';
    else if (name[n - 1] == 'R')
        name[n - 1] = 'L';
    return unit_index(name);
}

static void a_mirrored_pose_solves_to_mirrored_units(void **state)
{
    (void)state;
    const char *names[3] = {"AU12L", "AU2R", "AU15L"};
    const float values[3] = {0.5f, 0.4f, 0.3f};
    float *tg = pose_units(names, values, 3);
    /* Its mirror image, made geometrically: vertex v goes where its mirror vertex went,
     * reflected in x = 0. */
    float *mt = malloc(3 * (size_t)g.n * sizeof *mt);
    for (uint32_t v = 0; v < g.n; v++) {
        const float *p = tg + 3 * (size_t)g.mirror[v];
        mt[3 * v] = -p[0];
        mt[3 * v + 1] = p[1];
        mt[3 * v + 2] = p[2];
    }
    /* Regularised (the default factors), so that the answer is unique. */
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    fm_solve_report r1, r2;
    float *x1 = solve_and_check(&d, tg, 1e-2, &r1);
    float *x2 = solve_and_check(&d, mt, 1e-2, &r2);
    for (uint32_t i = 0; i < g.units; i++) {
        uint32_t j = mirror_unit(i);
        if (fabs(x1[i] - x2[j]) > 1e-4) {
            fm_action_unit_desc a;
            fm_action_unit_desc_default(&a);
            fm_rig_get_action_unit(g.rig, i, &a);
            fail_msg("%s: %.6g in the pose, its mirror %.6g in the mirrored one", a.name, x1[i],
                     x2[j]);
        }
    }
    assert_near(r1.rms_error, r2.rms_error, 1e-3 * r1.rms_error + 1e-7 * g.eye);
    /* The values say which side: AU12L is found, not AU12R. */
    assert_above(x1[unit_index("AU12L")], 0.3);
    assert_below(x1[unit_index("AU12R")], 0.05);
    free(x1);
    free(x2);
    free(mt);
    free(tg);
}

static void sparsity_prefers_the_bilateral_unit(void **state)
{
    (void)state;
    /* AU12 = AU12L + AU12R muscle for muscle; with sparsity the one value is cheaper than two:
     * |0.6| < |0.6| + |0.6|. */
    float *tg = fm_test_pose(g.rig, "AU12", 0.6f);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.sparsity = 1e-3f;
    fm_solve_report rep;
    float *x = solve_and_check(&d, tg, 1e-2, &rep);
    assert_above(x[unit_index("AU12")], 0.5);
    assert_below(x[unit_index("AU12L")] + x[unit_index("AU12R")], 0.05);
    free(x);
    free(tg);
}

static void a_warm_start_gives_the_same_answer(void **state)
{
    (void)state;
    const char *names[3] = {"AU27", "AU45L", "AU12"};
    const float values[3] = {0.4f, 0.7f, 0.6f};
    float *tg = pose_units(names, values, 3);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    fm_solver *s = make_solver(g.rig, &d);
    float *cold = malloc(g.units * sizeof *cold), *warm = malloc(g.units * sizeof *warm);
    float *far = malloc(g.units * sizeof *far);
    fm_solve_report rc = solve(s, tg, NULL, cold, g.units);
    /* From the answer itself; from out itself (initial may be out); from values beyond the
     * bounds, which are clamped first. */
    solve(s, tg, cold, warm, g.units);
    for (uint32_t i = 0; i < g.units; i++)
        assert_near(warm[i], cold[i], 1e-4);
    memcpy(warm, cold, g.units * sizeof *warm);
    fm_solve_report rw = solve(s, tg, warm, warm, g.units);
    for (uint32_t i = 0; i < g.units; i++)
        assert_near(warm[i], cold[i], 1e-4);
    assert_near(rw.rms_error, rc.rms_error, 1e-3 * rc.rms_error + 1e-7 * g.eye);
    for (uint32_t i = 0; i < g.units; i++)
        far[i] = (i % 2) ? 3.0f : -2.0f;
    solve(s, tg, far, warm, g.units);
    for (uint32_t i = 0; i < g.units; i++) {
        assert_between(warm[i], -1e-9, 1 + 1e-9);
        assert_near(warm[i], cold[i], 1e-3);
    }
    /* The same solver again from NULL: a solve keeps no state that changes the next one. */
    solve(s, tg, NULL, warm, g.units);
    assert_memory_equal(warm, cold, g.units * sizeof *warm);
    fm_solver_destroy(s);
    free(far);
    free(warm);
    free(cold);
    free(tg);
}

static void report_without_align_is_the_identity_pose(void **state)
{
    (void)state;
    float *tg = fm_test_pose(g.rig, "AU20L", 0.5f);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.max_iterations = 5;
    fm_solve_report rep;
    float *x = solve_and_check(&d, tg, 1e-2, &rep);
    assert_above(rep.rest_rms_error, rep.rms_error);
    assert_true(rep.iterations >= 1 && rep.iterations <= 5);
    assert_float_exact(rep.scale, 1.0f);
    for (int i = 0; i < 9; i++)
        assert_float_exact(rep.rotation[i], (i % 4 == 0) ? 1.0f : 0.0f);
    for (int i = 0; i < 3; i++)
        assert_float_exact(rep.translation[i], 0.0f);
    /* A report struct_size smaller than the struct: only that much is written. */
    fm_solver *s = make_solver(g.rig, &d);
    fm_solve_report small;
    memset(&small, 0xAB, sizeof small);
    small.struct_size = offsetof(fm_solve_report, rest_rms_error);
    assert_int_equal(fm_solver_solve(s, tg, 12, NULL, x, g.units, &small), FM_OK);
    assert_int_equal(small.iterations, rep.iterations);
    assert_int_equal(fm_test_bits(small.scale), 0xABABABABu);
    fm_solver_destroy(s);
    free(x);
    free(tg);
}

/* ---- FM_SOLVE_ALIGN ------------------------------------------------------------------------- */

static void align_finds_the_similarity_and_the_values(void **state)
{
    (void)state;
    const char *names[2] = {"AU12", "AU27"};
    const float values[2] = {0.6f, 0.3f};
    float *posed = pose_units(names, values, 2);
    uint32_t seed = 12;
    fm_test_similarity m = fm_test_random_similarity(&seed, 3.5, 2.0, g.eye);
    float *tg = malloc(3 * (size_t)g.n * sizeof *tg);
    for (uint32_t v = 0; v < g.n; v++) {
        double q[3];
        fm_test_apply(&m, posed + 3 * (size_t)v, q);
        for (int c = 0; c < 3; c++)
            tg[3 * v + c] = (float)q[c];
    }
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    d.flags = FM_SOLVE_ALIGN;
    fm_solver *s = make_solver(g.rig, &d);
    assert_int_equal(info_of(s).flags, FM_SOLVE_ALIGN);
    float *x = malloc(g.units * sizeof *x);
    fm_solve_report rep = solve(s, tg, NULL, x, g.units);
    fm_solver_destroy(s);
    /* The pose, to 1e-4 relative (float targets of size ~3.5 * 0.1 and a 3x3 closed form). */
    assert_near(rep.scale, m.s, 1e-4 * m.s);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++)
            assert_near(rep.rotation[3 * i + j], m.r[i][j], 1e-4);
        assert_near(rep.translation[i], m.t[i], 1e-4 * m.s * g.eye);
    }
    /* Proper: determinant +1. */
    const float *r = rep.rotation;
    double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                 r[2] * (r[3] * r[7] - r[4] * r[6]);
    assert_near(det, 1.0, 1e-5);
    /* Errors are in the rig's frame: the fit is as good as without a pose. */
    assert_below(rep.rms_error, 1e-4 * g.eye);
    float *p = pose_of(FM_SOLVE_ACTION_UNITS, x);
    double rms = rms_between(p, posed);
    if (rms > 1e-4 * g.eye)
        fail_msg("the aligned values pose %.3g eye distances (rms) from the untransformed pose",
                 rms / g.eye);
    free(p);
    free(x);
    free(tg);
    free(posed);
}

static void mediapipe_landmarks_in_a_camera_frame_solve_to_the_pose(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    /* What the solver is for: a tracker's 468 landmarks (the canonical face's vertex ids) in
     * its own frame and unit, turned into the rig's action units. */
    fm_mesh *raw = fm_test_mediapipe(0);
    fm_mesh_prepare_info pi;
    fm_mesh *mesh = fm_test_prepare_mediapipe(raw, 0, &pi);
    fm_mesh_destroy(raw);
    fm_rig *rig = fm_test_landmark_rig(mesh, NULL);
    fm_rig_info ri = fm_test_rig_info(rig);
    fm_rig_report rr;
    memset(&rr, 0, sizeof rr);
    rr.struct_size = sizeof rr;
    assert_int_equal(fm_rig_get_report(rig, &rr), FM_OK);
    enum { LANDMARKS = 468 };
    assert_true(ri.vertex_count >= LANDMARKS);

    fm_face *face = fm_test_face(rig, NULL, NULL);
    const char *names[4] = {"AU12L", "AU27", "AU45R", "AU2"};
    const float values[4] = {0.6f, 0.3f, 0.5f, 0.4f};
    for (int k = 0; k < 4; k++)
        assert_int_equal(fm_face_set_action_unit(face, names[k], values[k], NULL), FM_OK);
    float *posed = fm_test_evaluate(face);
    uint32_t seed = 468;
    fm_test_similarity m = fm_test_random_similarity(&seed, 40.0, 1.0, rr.scale);
    float *tg = malloc(3 * LANDMARKS * sizeof *tg);
    uint32_t *ids = malloc(LANDMARKS * sizeof *ids);
    for (uint32_t v = 0; v < LANDMARKS; v++) {
        ids[v] = v;
        double q[3];
        fm_test_apply(&m, posed + 3 * (size_t)v, q);
        for (int c = 0; c < 3; c++)
            tg[3 * v + c] = (float)q[c];
    }
    fm_solver_desc d = plain_desc(FM_SOLVE_ACTION_UNITS);
    d.flags = FM_SOLVE_ALIGN;
    d.vertex_count = LANDMARKS;
    d.vertices = ids;
    fm_solver *s = make_solver(rig, &d);
    float *x = malloc(ri.action_unit_count * sizeof *x);
    fm_solve_report rep = solve(s, tg, NULL, x, ri.action_unit_count);
    assert_near(rep.scale, m.s, 1e-4 * m.s);
    assert_below(rep.rms_error, 1e-4 * rr.scale);
    /* Posed, the values make the pose at every vertex (measured: 8e-7 eye distances). */
    assert_int_equal(fm_face_set_action_units(face, x, ri.action_unit_count, NULL), FM_OK);
    float *got = fm_test_evaluate(face);
    double worst = 0;
    for (uint32_t v = 0; v < ri.vertex_count; v++) {
        double e = 0;
        for (int c = 0; c < 3; c++) {
            double dc = (double)got[3 * v + c] - posed[3 * v + c];
            e += dc * dc;
        }
        worst = fmax(worst, sqrt(e));
    }
    if (worst > 1e-4 * rr.scale)
        fail_msg("a vertex is %.3g eye distances from the pose", worst / rr.scale);
    free(got);
    free(x);
    fm_solver_destroy(s);
    free(ids);
    free(tg);
    free(posed);
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    fm_mesh_destroy(mesh);
}

/* ---- bad arguments -------------------------------------------------------------------------- */

static void desc_default_is_as_documented(void **state)
{
    (void)state;
    fm_solver_desc d;
    memset(&d, 0xCD, sizeof d);
    fm_solver_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.space, FM_SOLVE_ACTION_UNITS);
    assert_int_equal(d.flags, 0);
    assert_int_equal(d.vertex_count, 0);
    assert_float_exact(d.regularization, 1e-4f);
    assert_float_exact(d.sparsity, 1e-4f);
    assert_int_equal(d.max_iterations, 0);
    assert_float_exact(d.tolerance, 0.0f);
    assert_null(d.vertices);
    assert_null(d.weights);
    assert_null(d.lower);
    assert_null(d.upper);
    assert_null(d.allocator);
}

/* Expects fm_solver_create to fail with `code`, *out NULL and a message naming the function. */
static void expect_create_fails(const fm_rig *rig, const fm_solver_desc *d, fm_result code,
                                const char *what)
{
    fm_solver *s = (fm_solver *)(uintptr_t)0x1;
    fm_error err;
    memset(&err, 0, sizeof err);
    fm_result r = fm_solver_create(rig, d, &s, &err);
    if (r != code)
        fail_msg("%s: expected %d, got %d (\"%s\")", what, (int)code, (int)r, err.message);
    if (s)
        fail_msg("%s: *out is not NULL after a failure", what);
    assert_int_equal(err.code, code);
    if (strncmp(err.message, "fm_solver_create: ", 18) != 0)
        fail_msg("%s: the message does not start with \"fm_solver_create: \": \"%s\"", what,
                 err.message);
    /* err may be NULL. */
    s = (fm_solver *)(uintptr_t)0x1;
    assert_int_equal(fm_solver_create(rig, d, &s, NULL), code);
    assert_null(s);
}

static void create_refuses_bad_arguments(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    const float nan = (float)NAN;
    fm_solver *s = NULL;

    expect_create_fails(NULL, &d, FM_ERR_INVALID_ARG, "NULL rig");
    assert_int_equal(fm_solver_create(t.rig, &d, NULL, NULL), FM_ERR_INVALID_ARG);

#define CASE(field_set, code)                                                                      \
    do {                                                                                           \
        fm_solver_desc_default(&d);                                                                \
        field_set;                                                                                 \
        expect_create_fails(t.rig, &d, code, #field_set);                                          \
    } while (0)

    CASE(d.struct_size = 0, FM_ERR_INVALID_ARG);
    CASE(d.space = 3, FM_ERR_INVALID_ARG);
    CASE(d.space = -1, FM_ERR_INVALID_ARG);
    CASE(d.flags = 1u << 5, FM_ERR_INVALID_ARG);
    CASE(d.vertex_count = 2, FM_ERR_INVALID_ARG); /* vertices NULL with a count */
    const uint32_t twice[3] = {1, 2, 1};
    CASE((d.vertex_count = 3, d.vertices = twice), FM_ERR_INVALID_ARG);
    const uint32_t past[2] = {1, 5};
    CASE((d.vertex_count = 2, d.vertices = past), FM_ERR_INDEX_RANGE);
    const uint32_t big[1] = {UINT32_MAX};
    CASE((d.vertex_count = 1, d.vertices = big), FM_ERR_INDEX_RANGE);
    const float w_nan[5] = {1, 1, nan, 1, 1}, w_inf[5] = {1, 1, INFINITY, 1, 1};
    const float w_neg[5] = {1, -0.5f, 1, 1, 1}, w_zero[5] = {0, 0, 0, 0, 0};
    CASE(d.weights = w_nan, FM_ERR_NOT_FINITE);
    CASE(d.weights = w_inf, FM_ERR_NOT_FINITE);
    CASE(d.weights = w_neg, FM_ERR_RANGE);
    CASE(d.weights = w_zero, FM_ERR_RANGE);
    const float lo[2] = {0.5f, 0}, hi[2] = {0.4f, 1}, b_nan[2] = {0, nan};
    CASE((d.lower = lo, d.upper = hi), FM_ERR_INVALID_ARG);
    CASE(d.lower = b_nan, FM_ERR_NOT_FINITE);
    CASE(d.upper = b_nan, FM_ERR_NOT_FINITE);
    CASE(d.regularization = nan, FM_ERR_NOT_FINITE);
    CASE(d.sparsity = INFINITY, FM_ERR_NOT_FINITE);
    CASE(d.regularization = -1e-3f, FM_ERR_RANGE);
    CASE(d.sparsity = -1e-3f, FM_ERR_RANGE);
    CASE(d.max_iterations = 1001, FM_ERR_RANGE);
    CASE(d.tolerance = 1.0f, FM_ERR_RANGE);
    CASE(d.tolerance = -0.1f, FM_ERR_RANGE);
    CASE((d.flags = FM_SOLVE_ALIGN, d.vertex_count = 2, d.vertices = A_V), FM_ERR_RANGE);
#undef CASE

    /* A descriptor from a newer header: bytes past this library's struct set are refused. */
    struct {
        fm_solver_desc d;
        uint64_t more;
    } newer;
    memset(&newer, 0, sizeof newer);
    fm_solver_desc_default(&newer.d);
    newer.d.struct_size = sizeof newer;
    newer.more = 1;
    expect_create_fails(t.rig, &newer.d, FM_ERR_INVALID_ARG, "a byte set past the struct");

    /* The message names the element at fault. */
    const struct {
        const uint32_t *vertices;
        const float *weights;
        const char *named;
    } named[3] = {
        {twice, NULL, "vertices[2]"}, {past, NULL, "vertices[1]"}, {NULL, w_neg, "weights[1]"}};
    for (int k = 0; k < 3; k++) {
        fm_solver_desc_default(&d);
        d.vertex_count = named[k].vertices ? 2 + (k == 0) : 0;
        d.vertices = named[k].vertices;
        d.weights = named[k].weights;
        fm_error err;
        s = NULL;
        assert_int_not_equal(fm_solver_create(t.rig, &d, &s, &err), FM_OK);
        if (!strstr(err.message, named[k].named))
            fail_msg("\"%s\" does not name %s", err.message, named[k].named);
    }

    /* The edges that are allowed. */
    fm_solver_desc_default(&d);
    d.max_iterations = 1000;
    d.tolerance = 0.999f;
    d.regularization = 0.0f;
    d.sparsity = 0.0f;
    const float w_one[5] = {0, 0, 0, 1, 0};
    d.weights = w_one;
    const float eq[2] = {0.5f, 0.5f};
    d.lower = eq;
    d.upper = eq;
    assert_int_equal(fm_solver_create(t.rig, &d, &s, NULL), FM_OK);
    /* lower = upper fixes the values: the solve can only report them. */
    float tg[15], x[2];
    targets_from(R1, tg);
    solve(s, tg, NULL, x, 2);
    assert_float_exact(x[0], 0.5f);
    assert_float_exact(x[1], 0.5f);
    fm_solver_destroy(s);
    fm_solver_destroy(NULL);

    /* A rig in sequential mode: its muscles do not add, so they cannot be solved apart. */
    tiny q;
    fm_muscle_desc ms[1] = {shape("A", 2, A_V, A_O)};
    tiny_open(&q, ms, 1, FM_COMBINE_SEQUENTIAL, 1.0f);
    fm_solver_desc_default(&d);
    expect_create_fails(q.rig, &d, FM_ERR_UNSUPPORTED, "sequential rig");
    tiny_close(&q);

    /* get_info. */
    s = make_solver(t.rig, &d);
    fm_solver_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(fm_solver_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_solver_get_info(s, NULL), FM_ERR_INVALID_ARG);
    info.struct_size = 0;
    assert_int_equal(fm_solver_get_info(s, &info), FM_ERR_INVALID_ARG);
    fm_solver_destroy(s);
    tiny_close(&t);
}

static void create_refuses_too_many_unknowns(void **state)
{
    (void)state;
    /* 1025 empty shapes (allowed by the layer: they move nothing). */
    enum { N = 1025 };
    fm_mesh *mesh = fm_test_points(POINTS, 5);
    fm_muscle_desc *ms = calloc(N, sizeof *ms);
    char(*names)[8] = calloc(N, sizeof *names);
    assert_non_null(ms);
    assert_non_null(names);
    for (int i = 0; i < N; i++) {
        snprintf(names[i], sizeof names[i], "m%04d", i);
        ms[i] = shape(names[i], 0, NULL, NULL);
    }
    fm_muscles *layer = fm_test_layer(mesh, ms, N, FM_COMBINE_ADDITIVE);
    const char *one = names[0];
    const float w = 1.0f;
    fm_action_unit_desc au = fm_test_action_unit("u", &one, &w, 1);
    fm_rig *rig = fm_test_rig(layer, &au, 1);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    expect_create_fails(rig, &d, FM_ERR_TOO_LARGE, "1025 muscles, action unit space");
    d.space = FM_SOLVE_MUSCLES;
    expect_create_fails(rig, &d, FM_ERR_TOO_LARGE, "1025 muscles, muscle space");
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);

    /* 1025 action units over one muscle: too many unknowns in action unit space only. */
    layer = fm_test_layer(mesh, ms, 1, FM_COMBINE_ADDITIVE);
    fm_action_unit_desc *units = calloc(N, sizeof *units);
    assert_non_null(units);
    for (int i = 0; i < N; i++)
        units[i] = fm_test_action_unit(names[i], &one, &w, 1);
    rig = fm_test_rig(layer, units, N);
    fm_solver_desc_default(&d);
    expect_create_fails(rig, &d, FM_ERR_TOO_LARGE, "1025 action units");
    d.space = FM_SOLVE_MUSCLES;
    fm_solver *s = make_solver(rig, &d);
    assert_int_equal(info_of(s).unknown_count, 1);
    fm_solver_destroy(s);
    fm_rig_destroy(rig);
    fm_muscles_destroy(layer);
    free(units);
    free(names);
    free(ms);
    fm_mesh_destroy(mesh);
}

/* Expects a solve to fail with `code` and write nothing to out or report. */
static void expect_solve_fails(fm_solver *s, const float *targets, uint32_t stride,
                               const float *initial, uint32_t count, fm_result code,
                               const char *what)
{
    float out[4];
    fm_solve_report rep;
    memset(out, 0x5A, sizeof out);
    memset(&rep, 0x5A, sizeof rep);
    rep.struct_size = sizeof rep;
    fm_result r = fm_solver_solve(s, targets, stride, initial, out, count, &rep);
    if (r != code)
        fail_msg("%s: expected %d, got %d", what, (int)code, (int)r);
    for (int i = 0; i < 4; i++)
        if (fm_test_bits(out[i]) != 0x5A5A5A5Au)
            fail_msg("%s: out[%d] written after a failure", what, i);
    const unsigned char *b = (const unsigned char *)&rep;
    for (size_t i = sizeof rep.struct_size; i < sizeof rep; i++)
        if (b[i] != 0x5A)
            fail_msg("%s: the report written after a failure (byte %zu)", what, i);
}

static void solve_refuses_bad_arguments_and_writes_nothing(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    fm_solver *s = make_solver(t.rig, &d);
    /* Room for 5 targets at a stride of 16, and a float past them for misalignment. */
    float buf[5 * 4 + 2];
    for (int i = 0; i < 22; i++)
        buf[i] = 0.25f;
    float tg[15];
    targets_from(R1, tg);
    float out[2];
    assert_int_equal(fm_solver_solve(s, tg, 12, NULL, out, 2, NULL), FM_OK);

    expect_solve_fails(NULL, tg, 12, NULL, 2, FM_ERR_INVALID_ARG, "NULL solver");
    expect_solve_fails(s, NULL, 12, NULL, 2, FM_ERR_INVALID_ARG, "NULL targets");
    assert_int_equal(fm_solver_solve(s, tg, 12, NULL, NULL, 2, NULL), FM_ERR_INVALID_ARG);
    expect_solve_fails(s, tg, 12, NULL, 1, FM_ERR_INVALID_ARG, "count 1 of 2");
    expect_solve_fails(s, tg, 12, NULL, 3, FM_ERR_INVALID_ARG, "count 3 of 2");
    expect_solve_fails(s, tg, 8, NULL, 2, FM_ERR_BAD_STRIDE, "stride 8");
    expect_solve_fails(s, tg, 0, NULL, 2, FM_ERR_BAD_STRIDE, "stride 0");
    expect_solve_fails(s, (const float *)((const char *)buf + 2), 16, NULL, 2, FM_ERR_MISALIGNED,
                       "targets at an odd address");
    expect_solve_fails(s, buf, 14, NULL, 2, FM_ERR_BAD_STRIDE, "stride 14, not whole floats");
    float bad[15];
    memcpy(bad, tg, sizeof bad);
    bad[13] = (float)NAN;
    expect_solve_fails(s, bad, 12, NULL, 2, FM_ERR_NOT_FINITE, "NaN target");
    bad[13] = -INFINITY;
    expect_solve_fails(s, bad, 12, NULL, 2, FM_ERR_NOT_FINITE, "infinite target");
    const float init_nan[2] = {0.5f, (float)NAN};
    expect_solve_fails(s, tg, 12, init_nan, 2, FM_ERR_NOT_FINITE, "NaN initial value");
    /* A report whose struct_size is too small to hold it. */
    fm_solve_report rep;
    memset(&rep, 0, sizeof rep);
    memset(out, 0x5A, sizeof out);
    assert_int_equal(fm_solver_solve(s, tg, 12, NULL, out, 2, &rep), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_test_bits(out[0]), 0x5A5A5A5Au);

    /* A stride of 16 with padding reads the same targets. */
    for (int v = 0; v < 5; v++)
        memcpy(buf + 4 * v, tg + 3 * v, 12);
    float a[2], b[2];
    assert_int_equal(fm_solver_solve(s, tg, 12, NULL, a, 2, NULL), FM_OK);
    assert_int_equal(fm_solver_solve(s, buf, 16, NULL, b, 2, NULL), FM_OK);
    assert_memory_equal(a, b, sizeof a);
    fm_solver_destroy(s);
    tiny_close(&t);
}

static void align_needs_three_vertices(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.flags = FM_SOLVE_ALIGN;
    const uint32_t v[3] = {0, 1, 2};
    d.vertices = v;
    d.vertex_count = 2;
    expect_create_fails(t.rig, &d, FM_ERR_RANGE, "FM_SOLVE_ALIGN with 2 vertices");
    d.vertex_count = 3;
    fm_solver *s = make_solver(t.rig, &d);
    fm_solver_destroy(s);
    tiny_close(&t);
}

/* ---- allocation ----------------------------------------------------------------------------- */

typedef struct make_args {
    const fm_rig *rig;
    int32_t space;
    uint32_t flags;
} make_args;

static fm_result make_solver_with(void *ctx, const fm_allocator *allocator, void **made,
                                  fm_error *err)
{
    const make_args *a = ctx;
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.space = a->space;
    d.flags = a->flags;
    d.allocator = allocator;
    fm_solver *s = *made;
    fm_result r = fm_solver_create(a->rig, &d, &s, err);
    *made = s;
    if (r != FM_OK && err && strncmp(err->message, "fm_solver_create: ", 18) != 0)
        fail_msg("the message does not name fm_solver_create: \"%s\"", err->message);
    return r;
}

static void create_fails_cleanly_at_every_allocation_and_solve_never_allocates(void **state)
{
    (void)state;
    tiny t;
    tiny_shapes(&t, 2);
    const fm_rig *rigs[2] = {t.rig, g.rig};
    for (int k = 0; k < 2; k++)
        for (int32_t space = 0; space <= FM_SOLVE_ARKIT; space++)
            for (int mode = FM_TEST_FAIL_ONCE; mode <= FM_TEST_FAIL_FROM; mode++) {
                make_args a = {rigs[k], space, k ? FM_SOLVE_ALIGN : 0u};
                fm_test_alloc ta;
                fm_error err;
                void *made = NULL;
                fm_test_fail_each_allocation_mode(&ta, mode, 200, make_solver_with, &a, &made,
                                                  &err);
                /* Everything a solve uses was allocated here. */
                fm_solver *s = made;
                uint32_t n = k ? g.n : 5, count = info_of(s).unknown_count;
                float *tg = malloc(3 * (size_t)n * sizeof *tg);
                float *x = malloc(count * sizeof *x);
                memcpy(tg, k ? g.rest : POINTS, 3 * (size_t)n * sizeof *tg);
                tg[4] += 0.01f; /* something to fit */
                long calls = ta.calls;
                fm_solve_report rep = new_report();
                assert_int_equal(fm_solver_solve(s, tg, 12, NULL, x, count, &rep), FM_OK);
                assert_int_equal(ta.calls, calls);
                fm_solver_destroy(s);
                assert_int_equal(ta.live_blocks, 0);
                assert_int_equal(ta.live_bytes, 0);
                free(x);
                free(tg);
            }
    tiny_close(&t);
}

int main(void)
{
    const struct CMUnitTest tiny_tests[] = {
        cmocka_unit_test(one_shape_unconstrained_answer_is_d_dot_r_over_d_dot_d),
        cmocka_unit_test(regularization_divides_by_one_plus_it),
        cmocka_unit_test(sparsity_shifts_a_positive_value_by_s_times_sparsity),
        cmocka_unit_test(weights_scale_each_vertex_and_s),
        cmocka_unit_test(a_weight_of_zero_ignores_its_vertex),
        cmocka_unit_test(the_order_of_the_vertices_does_not_matter),
        cmocka_unit_test(bounds_clamp_the_answer),
        cmocka_unit_test(an_action_units_channel_weight_scales_its_motion),
        cmocka_unit_test(a_linear_muscle_solves_with_its_falloff),
        cmocka_unit_test(two_overlapping_shapes_solve_their_normal_equations),
        cmocka_unit_test(an_active_bound_leaves_the_other_unknown_its_own_best),
        cmocka_unit_test(an_unknown_that_moves_no_target_is_zero_and_not_in_s),
        cmocka_unit_test(desc_default_is_as_documented),
        cmocka_unit_test(create_refuses_bad_arguments),
        cmocka_unit_test(create_refuses_too_many_unknowns),
        cmocka_unit_test(solve_refuses_bad_arguments_and_writes_nothing),
        cmocka_unit_test(align_needs_three_vertices),
    };
    const struct CMUnitTest rig_tests[] = {
        cmocka_unit_test(rest_targets_solve_to_zeros),
        cmocka_unit_test(displacement_units_are_reproduced),
        cmocka_unit_test(rotations_converge_over_several_iterations),
        cmocka_unit_test(muscle_space_recovers_the_activations),
        cmocka_unit_test(arkit_space_reproduces_a_baked_shape),
        cmocka_unit_test(every_arkit_shape_solves_back),
        cmocka_unit_test(a_mirrored_pose_solves_to_mirrored_units),
        cmocka_unit_test(sparsity_prefers_the_bilateral_unit),
        cmocka_unit_test(a_warm_start_gives_the_same_answer),
        cmocka_unit_test(report_without_align_is_the_identity_pose),
        cmocka_unit_test(align_finds_the_similarity_and_the_values),
        cmocka_unit_test(mediapipe_landmarks_in_a_camera_frame_solve_to_the_pose),
        cmocka_unit_test(create_fails_cleanly_at_every_allocation_and_solve_never_allocates),
    };
    int failed = cmocka_run_group_tests_name("solver on tiny rigs", tiny_tests, NULL, NULL);
    failed += cmocka_run_group_tests_name("solver on the default rig", rig_tests, rig_setup,
                                          rig_teardown);
    return failed;
}
