/* Evaluation (lib/muscle/evaluate.c, lib/muscle/kernel_scalar.c): properties of the two combine
 * modes, the range form, strides, alignment, concurrency and argument checks. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"
#include "formula.h"
#include "muscle.h"

#define GRID 24 /* 25 x 25 vertices, spaced 0.25: a 6 x 6 patch */
#define VERTICES ((GRID + 1) * (GRID + 1))
#define MUSCLES 6

/* How many vertices muscle i of the layer can move (the test fails on an error). */
static uint32_t influence_of(const fm_muscles *layer, uint32_t i)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
    uint32_t count = UINT32_MAX;
    assert_int_equal(fm_muscles_get_muscle(layer, i, &d, &count), FM_OK);
    return count;
}

/* Six overlapping muscles of every displacement kind plus a rotation, on the grid. */
static void rig(fm_muscle_desc ms[MUSCLES])
{
    static const char *names[MUSCLES] = {"zeta", "alpha", "mid", "ring", "pinch", "turn"};
    for (int i = 0; i < MUSCLES; i++) {
        fm_muscle_desc_default(&ms[i], FM_MUSCLE_LINEAR);
        ms[i].name = names[i];
        ms[i].min_activation = -1.0f;
        ms[i].max_activation = 2.0f;
    }
    ms[0].origin[0] = -1.0f, ms[0].target[0] = -0.2f, ms[0].target[1] = 0.7f, ms[0].radius = 2.5f;
    ms[1].origin[0] = 1.0f, ms[1].target[0] = 0.4f, ms[1].target[2] = 0.5f, ms[1].radius = 2.0f;
    ms[2].origin[1] = 0.5f, ms[2].target[1] = -0.5f, ms[2].radius = 1.5f;
    ms[3].kind = FM_MUSCLE_SPHINCTER;
    ms[3].radius = 2.0f, ms[3].gain[0] = 0.8f, ms[3].gain[1] = -0.4f, ms[3].gain[2] = 0.3f;
    ms[3].target[2] = 0.5f;
    ms[4].kind = FM_MUSCLE_WATERS;
    ms[4].origin[0] = 0.5f, ms[4].origin[2] = 1.0f, ms[4].target[0] = 1.5f, ms[4].target[2] = -1.0f;
    ms[4].fall_start = 0.5f, ms[4].fall_end = 3.0f, ms[4].zone_degrees = 60.0f;
    ms[5].kind = FM_MUSCLE_ROTATION;
    ms[5].origin[1] = -1.5f, ms[5].radius = 2.0f, ms[5].pivot[1] = 1.0f, ms[5].pivot[2] = -1.0f;
    ms[5].angle_per_unit = 0.4f;
}

static const float acts[MUSCLES] = {0.9f, -0.6f, 1.3f, 0.7f, 0.8f, 1.0f};

static void zero_activation_gives_rest_pose_bit_exactly(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    static float rest[VERTICES * 3], out[VERTICES * 3];
    assert_int_equal(fm_mesh_get_positions(mesh, rest, 12), FM_OK);
    const float zeros[MUSCLES] = {0, -0.0f, 0, 0, 0, 0};
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, mode);
        memset(out, 0xab, sizeof out);
        assert_int_equal(fm_muscles_evaluate(layer, zeros, MUSCLES, out, 12), FM_OK);
        assert_memory_equal(out, rest, sizeof rest);
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void zero_activation_keeps_negative_zeros_and_skips_rotations(void **state)
{
    (void)state;
    /* A muscle at activation 0 must not be applied at all: adding its zero displacement would
     * turn a -0 coordinate into +0, and turning by angle 0 about a pivot off the coordinates'
     * float grid would round (p - pivot) + pivot. Both muscles reach every point. */
    const float p[] = {0.7f, 0.2f, -0.0f, 0.1f, 0.3f, 0.35f, -0.0f, -0.0f, -0.0f};
    fm_mesh *mesh = fm_test_points(p, 3);
    fm_muscle_desc ms[2];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "lin";
    ms[0].origin[0] = 0.5f, ms[0].target[0] = 0.6f, ms[0].target[1] = 0.3f, ms[0].radius = 2.0f;
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_ROTATION);
    ms[1].name = "rot";
    ms[1].origin[0] = 0.3f, ms[1].radius = 3.0f;
    ms[1].pivot[0] = 0.1f, ms[1].pivot[1] = 0.3f, ms[1].pivot[2] = 0.05f;
    ms[1].axis[0] = 0.3f, ms[1].axis[1] = 0.4f, ms[1].axis[2] = 0.5f;
    ms[1].angle_per_unit = 0.7f;
    const float zeros[2] = {0.0f, -0.0f};
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, ms, 2, mode);
        assert_int_equal(influence_of(layer, 0), 3);
        assert_int_equal(influence_of(layer, 1), 3);
        float out[9];
        assert_int_equal(fm_muscles_evaluate(layer, zeros, 2, out, 12), FM_OK);
        assert_memory_equal(out, p, sizeof p);
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void additive_result_is_bit_identical_for_any_muscle_order(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES], shuffled[MUSCLES];
    rig(ms);
    static float first[VERTICES * 3], other[VERTICES * 3];
    fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, FM_COMBINE_ADDITIVE);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, first, 12), FM_OK);
    fm_muscles_destroy(layer);
    /* Every rotation of the definition order, and a reversal, with activations to match. */
    for (int shift = 1; shift <= MUSCLES; shift++) {
        float a[MUSCLES];
        for (int i = 0; i < MUSCLES; i++) {
            int from = shift == MUSCLES ? MUSCLES - 1 - i : (i + shift) % MUSCLES;
            shuffled[i] = ms[from];
            a[i] = acts[from];
        }
        layer = fm_test_layer(mesh, shuffled, MUSCLES, FM_COMBINE_ADDITIVE);
        assert_int_equal(fm_muscles_evaluate(layer, a, MUSCLES, other, 12), FM_OK);
        assert_memory_equal(first, other, sizeof first);
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void additive_displacement_is_the_sum_of_single_muscles(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    static float rest[VERTICES * 3], all[VERTICES * 3], one[VERTICES * 3], sum[VERTICES * 3];
    fm_mesh_get_positions(mesh, rest, 12);
    fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, FM_COMBINE_ADDITIVE);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, all, 12), FM_OK);
    memcpy(sum, rest, sizeof rest);
    for (int m = 0; m < MUSCLES; m++) {
        float a[MUSCLES] = {0};
        a[m] = acts[m];
        assert_int_equal(fm_muscles_evaluate(layer, a, MUSCLES, one, 12), FM_OK);
        for (int i = 0; i < VERTICES * 3; i++)
            sum[i] += one[i] - rest[i];
    }
    /* Equal up to float rounding of the sums (|positions| < 4, six terms). */
    for (int i = 0; i < VERTICES * 3; i++)
        assert_float_equal(all[i], sum[i], 1e-5);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void additive_displacement_muscles_are_linear_in_activation(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    static float rest[VERTICES * 3], once[VERTICES * 3], twice[VERTICES * 3];
    fm_mesh_get_positions(mesh, rest, 12);
    fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES - 1, FM_COMBINE_ADDITIVE); /* no rotation */
    float a[MUSCLES], b[MUSCLES];
    for (int i = 0; i < MUSCLES - 1; i++) {
        a[i] = acts[i] * 0.5f;
        b[i] = acts[i];
    }
    fm_muscles_evaluate(layer, a, MUSCLES - 1, once, 12);
    fm_muscles_evaluate(layer, b, MUSCLES - 1, twice, 12);
    for (int i = 0; i < VERTICES * 3; i++)
        assert_float_equal(twice[i] - rest[i], 2.0f * (once[i] - rest[i]), 1e-5);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

/* Mirrors a descriptor in the plane x = 0. */
static fm_muscle_desc mirrored(fm_muscle_desc d, const char *name)
{
    d.name = name;
    d.origin[0] = -d.origin[0], d.target[0] = -d.target[0], d.pivot[0] = -d.pivot[0];
    if (d.side != FM_SIDE_BOTH)
        d.side = d.side == FM_SIDE_LEFT ? FM_SIDE_RIGHT : FM_SIDE_LEFT;
    return d;
}

static void symmetric_rig_gives_mirror_symmetric_frames(void **state)
{
    (void)state;
    /* The grid is symmetric about x = 0: vertex (i, j) mirrors to (GRID - i, j). Every muscle
     * has its mirror image (or is its own: the sphincter on the midline, the rotation about an
     * x axis), so with equal activations each frame must be its own mirror image. */
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[8];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "zyg_l";
    ms[0].origin[0] = 1.0f, ms[0].origin[1] = -0.5f;
    ms[0].target[0] = 1.6f, ms[0].target[1] = 0.3f, ms[0].target[2] = 0.4f, ms[0].radius = 1.8f;
    ms[1] = mirrored(ms[0], "zyg_r");
    fm_muscle_desc_default(&ms[2], FM_MUSCLE_WATERS);
    ms[2].name = "brow_l";
    ms[2].origin[0] = 0.7f, ms[2].origin[1] = 1.5f, ms[2].origin[2] = 0.5f;
    ms[2].target[0] = 1.2f, ms[2].target[1] = 2.5f, ms[2].target[2] = -0.8f;
    ms[2].fall_start = 0.3f, ms[2].fall_end = 3.0f, ms[2].zone_degrees = 50.0f;
    ms[3] = mirrored(ms[2], "brow_r");
    fm_muscle_desc_default(&ms[4], FM_MUSCLE_LINEAR); /* one-sided, crossing the midline */
    ms[4].name = "half_l";
    ms[4].side = FM_SIDE_LEFT;
    ms[4].origin[0] = 0.2f, ms[4].target[0] = 0.2f, ms[4].target[1] = -0.6f, ms[4].radius = 1.5f;
    ms[5] = mirrored(ms[4], "half_r");
    fm_muscle_desc_default(&ms[6], FM_MUSCLE_SPHINCTER);
    ms[6].name = "mouth";
    ms[6].origin[1] = -1.0f, ms[6].target[1] = -1.0f, ms[6].radius = 1.5f;
    ms[6].gain[0] = 0.6f, ms[6].gain[1] = -0.3f, ms[6].gain[2] = 0.2f;
    fm_muscle_desc_default(&ms[7], FM_MUSCLE_ROTATION);
    ms[7].name = "jaw";
    ms[7].origin[1] = -2.5f, ms[7].radius = 2.0f, ms[7].pivot[1] = 0.5f, ms[7].pivot[2] = -1.0f;
    ms[7].angle_per_unit = 0.3f;
    const float a[8] = {0.8f, 0.8f, 0.6f, 0.6f, 0.9f, 0.9f, 0.7f, 0.5f};
    fm_muscles *layer = fm_test_layer(mesh, ms, 8, FM_COMBINE_ADDITIVE);
    static float out[VERTICES * 3];
    assert_int_equal(fm_muscles_evaluate(layer, a, 8, out, 12), FM_OK);
    float worst = 0.0f, moved = 0.0f;
    for (int j = 0; j <= GRID; j++)
        for (int i = 0; i <= GRID; i++) {
            const float *p = out + 3 * (j * (GRID + 1) + i);
            const float *q = out + 3 * (j * (GRID + 1) + (GRID - i));
            worst = fmaxf(worst, fabsf(p[0] + q[0]));
            worst = fmaxf(worst, fmaxf(fabsf(p[1] - q[1]), fabsf(p[2] - q[2])));
            moved = fmaxf(moved, fabsf(p[2]));
        }
    assert_true(moved > 0.1f); /* the frame is far from rest */
    /* Mirrored sums may round differently: a few ulps of coordinates below 4. */
    assert_true(worst < 2e-6f);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void sequential_muscle_acts_on_previous_output(void **state)
{
    (void)state;
    /* Two linear muscles on one point. The first moves P from (1, 0, 0) to (1, 1, 0)
     * (w(0) = 1 since Po = P). The second, with Po = (1, 1, 0), sees the moved point at its
     * force point (w = 1) and moves it by (0, 0, 1); additively it would see the rest point at
     * distance 1 = R/2 and move it by only half of that. */
    const float p[] = {1, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "up";
    ms[0].origin[0] = 1.0f, ms[0].target[0] = 1.0f, ms[0].target[1] = 1.0f, ms[0].radius = 2.0f;
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_LINEAR);
    ms[1].name = "out";
    ms[1].origin[0] = 1.0f, ms[1].origin[1] = 1.0f;
    ms[1].target[0] = 1.0f, ms[1].target[1] = 1.0f, ms[1].target[2] = 1.0f, ms[1].radius = 2.0f;
    const float a[2] = {1.0f, 1.0f};
    float out[3];
    fm_muscles *seq = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
    assert_int_equal(fm_muscles_evaluate(seq, a, 2, out, 12), FM_OK);
    assert_float_equal(out[0], 1.0, 1e-6);
    assert_float_equal(out[1], 1.0, 1e-6);
    assert_float_equal(out[2], 1.0, 1e-6);
    fm_muscles *add = fm_test_layer(mesh, ms, 2, FM_COMBINE_ADDITIVE);
    assert_int_equal(fm_muscles_evaluate(add, a, 2, out, 12), FM_OK);
    assert_float_equal(out[2], 0.5, 1e-6);
    fm_muscles_destroy(seq);
    fm_muscles_destroy(add);
    fm_mesh_destroy(mesh);
}

static void sequential_muscle_moves_vertices_pushed_into_its_reach(void **state)
{
    (void)state;
    /* The point starts 3 units from the second muscle's force point (R = 1), out of its reach;
     * the first muscle carries it exactly there, so the second must then move it fully. */
    const float p[] = {0, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "carry";
    ms[0].target[0] = 3.0f;
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_LINEAR);
    ms[1].name = "lift";
    ms[1].origin[0] = 3.0f, ms[1].target[0] = 3.0f, ms[1].target[1] = 1.0f;
    const float a[2] = {1.0f, 1.0f};
    float out[3];
    fm_muscles *seq = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
    assert_int_equal(influence_of(seq, 1), 1);
    assert_int_equal(fm_muscles_evaluate(seq, a, 2, out, 12), FM_OK);
    assert_float_exact(out[0], 3.0f); /* w(0) = 1 both times */
    assert_float_exact(out[1], 1.0f);
    assert_float_exact(out[2], 0.0f);
    fm_muscles *add = fm_test_layer(mesh, ms, 2, FM_COMBINE_ADDITIVE);
    assert_int_equal(influence_of(add, 1), 0);
    fm_muscles_destroy(seq);
    fm_muscles_destroy(add);
    fm_mesh_destroy(mesh);
}

static void sequential_muscle_leaves_vertices_carried_out_of_its_box(void **state)
{
    (void)state;
    /* The second muscle (R = 2, box [-1, 1]^3) lists the point, which rests at (0.5, 0, 0)
     * inside its box. The first carries it by Pd - Po = (1, 0, 0) at w(0) = 1 to (1.5, 0, 0),
     * still within R but out of the box, so the second must leave it there (its formula
     * alone would lift it by w(1.5) = 0.15). Every step is exact in float. */
    const float p[] = {0.5f, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "carry";
    ms[0].origin[0] = 0.5f, ms[0].target[0] = 1.5f;
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_LINEAR);
    ms[1].name = "boxed";
    ms[1].target[2] = 1.0f, ms[1].radius = 2.0f;
    ms[1].flags = FM_MUSCLE_HAS_BOX;
    for (int i = 0; i < 3; i++) {
        ms[1].box_min[i] = -1.0f;
        ms[1].box_max[i] = 1.0f;
    }
    fm_muscles *seq = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
    assert_int_equal(influence_of(seq, 1), 1);
    const float a[2] = {1.0f, 1.0f};
    float out[3];
    assert_int_equal(fm_muscles_evaluate(seq, a, 2, out, 12), FM_OK);
    assert_float_exact(out[0], 1.5f);
    assert_float_exact(out[1], 0.0f);
    assert_float_exact(out[2], 0.0f);
    fm_muscles_destroy(seq);
    fm_mesh_destroy(mesh);
}

static void sequential_reach_allows_for_float_rounding_of_earlier_moves(void **state)
{
    (void)state;
    /* The first muscle moves the point by 3.1e-5, which float rounds to one ulp at 1000
     * (6.1e-5): just enough to bring it within R of the second muscle. The margin must cover the
     * rounding, not only the exact bound. */
    const float p[] = {1000.00006103515625f, 0, 0};
    fm_mesh *mesh = fm_test_points(p, 1);
    fm_muscle_desc ms[2];
    fm_muscle_desc_default(&ms[0], FM_MUSCLE_LINEAR);
    ms[0].name = "nudge";
    ms[0].target[0] = 3.1e-5f;
    ms[0].radius = 1e6f;
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_PINCH);
    ms[1].name = "grab";
    ms[1].origin[0] = ms[1].target[0] = 3000.0f;
    ms[1].radius = 2000.0f;
    const float a[2] = {1.0f, 1.0f};
    fm_muscles *seq = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
    float once[3], out[3];
    const float first_only[2] = {1.0f, 0.0f};
    assert_int_equal(fm_muscles_evaluate(seq, first_only, 2, once, 12), FM_OK);
    assert_true(3000.0f - once[0] < 2000.0f); /* the nudge did bring it into reach */
    assert_int_equal(fm_muscles_evaluate(seq, a, 2, out, 12), FM_OK);
    /* Pinch from there: x + (3000 - x) / (3000 - x + 1), about 0.9995 further. */
    double x = once[0], expected = x + (3000.0 - x) / (3000.0 - x + 1.0);
    assert_float_equal(out[0], expected, 1e-3);
    fm_muscles_destroy(seq);
    fm_mesh_destroy(mesh);
}

/* The point starts at `start`, out of reach of a linear muscle of radius `reach` placed at
 * `landing` to lift what it finds there by (0, 0, 1). `first`, at activation t, carries the
 * point exactly onto that force point (each test works out where by hand), so in sequential
 * mode the layer must list the point for the lift and then lift it fully: w(0) = 1. */
static void expect_carried_into_reach(const float start[3], fm_muscle_desc first, float t,
                                      const float landing[3], float reach)
{
    fm_mesh *mesh = fm_test_points(start, 1);
    fm_muscle_desc ms[2];
    ms[0] = first;
    ms[0].name = "carry";
    fm_muscle_desc_default(&ms[1], FM_MUSCLE_LINEAR);
    ms[1].name = "lift";
    for (int i = 0; i < 3; i++)
        ms[1].origin[i] = ms[1].target[i] = landing[i];
    ms[1].target[2] += 1.0f;
    ms[1].radius = reach;
    fm_muscles *add = fm_test_layer(mesh, ms, 2, FM_COMBINE_ADDITIVE);
    assert_int_equal(influence_of(add, 1), 0); /* out of reach at rest */
    fm_muscles *seq = fm_test_layer(mesh, ms, 2, FM_COMBINE_SEQUENTIAL);
    assert_int_equal(influence_of(seq, 1), 1);
    const float a[2] = {t, 1.0f};
    float out[3];
    assert_int_equal(fm_muscles_evaluate(seq, a, 2, out, 12), FM_OK);
    /* Most steps are exact in float; the sphincter's cos^2(pi/4) and the half turn's sin(pi)
     * leave a few ulps of coordinates up to 2 (an ulp at 2 is 2.4e-7). */
    assert_float_equal(out[0], landing[0], 1e-6);
    assert_float_equal(out[1], landing[1], 1e-6);
    assert_float_equal(out[2], landing[2] + 1.0, 1e-6);
    fm_muscles_destroy(add);
    fm_muscles_destroy(seq);
    fm_mesh_destroy(mesh);
}

static void sequential_reach_covers_the_full_pull_of_a_pinch(void **state)
{
    (void)state;
    /* Po = Pd = 0, R = 10: P = (3, 0, 0) has |Po - P| = 3 and moves by (Pd - P) / 4 to
     * (2.25, 0, 0). The pull comes from |Pd - P|, up to |Pd - Po| + R, not from |Pd - Po| = 0;
     * the lift there (R = 1/2) is 0.75 from the rest point. */
    const float start[3] = {3, 0, 0}, landing[3] = {2.25f, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_PINCH);
    d.radius = 10.0f;
    expect_carried_into_reach(start, d, 1.0f, landing, 0.5f);
}

static void sequential_reach_covers_a_sphincter_scaled_by_its_gain(void **state)
{
    (void)state;
    /* Po = Pd = 0, R = 1, K = 10: P = (0.5, 0, 0) has w = cos^2(pi/4) = 1/2 and moves by
     * 10 w (Pd - P) = (-2.5, 0, 0) to (-2, 0, 0), 2.5 from where it rests; without the gain
     * the bound would be 1. */
    const float start[3] = {0.5f, 0, 0}, landing[3] = {-2, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_SPHINCTER);
    d.gain[0] = d.gain[1] = d.gain[2] = 10.0f;
    expect_carried_into_reach(start, d, 1.0f, landing, 0.5f);
}

static void sequential_reach_covers_a_sphincter_on_turned_axes(void **state)
{
    (void)state;
    /* The same pull along y: K = (10, 0, 0) on the rows (0, 1, 0), (0, 0, 1), (1, 0, 0), so
     * gain[0] acts along y. P = (0, 0.5, 0) has w = 1/2 and moves by (0, -2.5, 0). */
    const float start[3] = {0, 0.5f, 0}, landing[3] = {0, -2, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_SPHINCTER);
    d.gain[0] = 10.0f, d.gain[1] = d.gain[2] = 0.0f;
    const float rows[9] = {0, 1, 0, 0, 0, 1, 1, 0, 0};
    memcpy(d.gain_axes, rows, sizeof rows);
    expect_carried_into_reach(start, d, 1.0f, landing, 0.5f);
}

static void sequential_reach_covers_the_full_pull_of_a_waters_muscle(void **state)
{
    (void)state;
    /* Head (1, 0, 0), tail 0, zone 60 degrees: P = (1.9, 0, 0) lies on the axis (cos a = 1),
     * before fall_start = 1.95, so it moves by vb (1 - 1 / cos 60) = -vb, onto the tail. */
    const float start[3] = {1.9f, 0, 0}, landing[3] = {0, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_WATERS);
    d.origin[0] = 1.0f;
    d.fall_start = 1.95f;
    d.fall_end = 2.0f;
    d.zone_degrees = 60.0f;
    expect_carried_into_reach(start, d, 1.0f, landing, 0.5f);
}

static void sequential_reach_covers_a_half_turn(void **state)
{
    (void)state;
    /* pi per unit about z through the pivot 0, falloff centred on P = (1, 0, 0) (w = 1): P
     * turns to (-1, 0, 0), a chord of 2 |P - pivot|, though its falloff reaches only 1/2. */
    const float start[3] = {1, 0, 0}, landing[3] = {-1, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    d.origin[0] = 1.0f;
    d.radius = 0.5f;
    d.axis[0] = 0.0f, d.axis[2] = 1.0f;
    d.angle_per_unit = (float)PI;
    expect_carried_into_reach(start, d, 1.0f, landing, 0.25f);
}

static void sequential_reach_covers_negative_activations(void **state)
{
    (void)state;
    /* Activations in [-1, 0.1]: at -1 the point at the force point moves by -(Pd - Po) =
     * (-1, 0, 0); a bound from max_activation alone would be 0.1. */
    const float start[3] = {0, 0, 0}, landing[3] = {-1, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    d.target[0] = 1.0f;
    d.radius = 10.0f;
    d.min_activation = -1.0f;
    d.max_activation = 0.1f;
    expect_carried_into_reach(start, d, -1.0f, landing, 0.5f);
}

static void sequential_reach_covers_muscles_with_disjoint_boxes(void **state)
{
    (void)state;
    /* R = 1/2 at the origin, Pd - Po = (2, 0, 0): the point moves to (2, 0, 0), though the
     * carrying muscle's box [-0.5, 0.5] on x is 1 away from the lift's [1.5, 2.5]. */
    const float start[3] = {0, 0, 0}, landing[3] = {2, 0, 0};
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
    d.target[0] = 2.0f;
    d.radius = 0.5f;
    expect_carried_into_reach(start, d, 1.0f, landing, 0.5f);
}

/* A small deterministic generator, so each run tests the same rigs. */
static float uniform(uint32_t *seed, float lo, float hi)
{
    *seed = *seed * 1664525u + 1013904223u;
    return lo + (hi - lo) * (float)(*seed >> 8) / 16777216.0f;
}

static void random_muscle(uint32_t *seed, fm_muscle_desc *d, char *name, size_t name_size,
                          int index)
{
    static const fm_muscle_kind kinds[] = {FM_MUSCLE_LINEAR, FM_MUSCLE_PINCH, FM_MUSCLE_SPHINCTER,
                                           FM_MUSCLE_WATERS, FM_MUSCLE_ROTATION};
    fm_muscle_kind kind = kinds[(*seed >> 16) % 5];
    fm_muscle_desc_default(d, kind);
    snprintf(name, name_size, "m%02d", index);
    d->name = name;
    for (int i = 0; i < 3; i++) {
        d->origin[i] = uniform(seed, -2.5f, 2.5f);
        d->target[i] = d->origin[i] + uniform(seed, -1.0f, 1.0f);
        d->gain[i] = uniform(seed, -1.0f, 1.0f);
        d->pivot[i] = uniform(seed, -2.0f, 2.0f);
        d->axis[i] = uniform(seed, -1.0f, 1.0f);
    }
    d->origin[2] = uniform(seed, -0.5f, 0.5f);
    d->radius = uniform(seed, 0.5f, 2.5f);
    d->fall_start = uniform(seed, 0.0f, 1.0f);
    d->fall_end = d->fall_start + uniform(seed, 0.5f, 3.0f);
    d->zone_degrees = uniform(seed, 20.0f, 80.0f);
    d->angle_per_unit = uniform(seed, -0.6f, 0.6f);
    d->min_activation = -2.0f;
    d->max_activation = 2.0f;
    d->side = (int32_t)((*seed >> 20) % 3);
    if ((*seed >> 12) % 4 == 0) { /* sometimes a box tighter than the reach */
        d->flags = FM_MUSCLE_HAS_BOX;
        for (int i = 0; i < 3; i++) {
            d->box_min[i] = d->origin[i] - uniform(seed, 0.2f, 1.5f);
            d->box_max[i] = d->origin[i] + uniform(seed, 0.2f, 1.5f);
        }
    }
    /* Half the sphincters on turned axes: the rows of the rotation by angle about a random
     * axis. Their own generator leaves every other muscle as before. */
    uint32_t side_seed = *seed ^ 0x9e3779b9u;
    if (kind == FM_MUSCLE_SPHINCTER && uniform(&side_seed, 0.0f, 1.0f) < 0.5f) {
        double k[3] = {uniform(&side_seed, -1, 1), uniform(&side_seed, -1, 1),
                       uniform(&side_seed, -1, 1) + 1.5};
        double n = sqrt(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]);
        double a = uniform(&side_seed, -3.1f, 3.1f), c = cos(a), s = sin(a);
        for (int i = 0; i < 3; i++)
            k[i] /= n;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                /* Rodrigues: c I + s [k]x + (1 - c) k k^T */
                double cross = i == j ? 0.0 : (j == (i + 1) % 3 ? -1.0 : 1.0) * k[3 - i - j];
                d->gain_axes[3 * i + j] =
                    (float)((i == j ? c : 0.0) + s * cross + (1.0 - c) * k[i] * k[j]);
            }
    }
}

/* The sequential model applied literally: every muscle, in order, tested on every vertex at
 * its current position. The library must give the same frame while visiting only its lists. */
static void sequential_reference(const fm_muscles *layer, const float *activation, float *out)
{
    const fm_mesh *mesh = layer->mesh;
    fm_mesh_get_positions(mesh, out, 12);
    for (uint32_t i = 0; i < layer->count; i++) {
        const fm__muscle *m = &layer->muscles[i];
        float t = fminf(fmaxf(activation[i], m->min_activation), m->max_activation);
        if (t == 0.0f)
            continue;
        for (uint32_t v = 0; v < mesh->vertex_count; v++) {
            float *o = out + 3 * v, x = mesh->x[v];
            if ((m->desc.side == FM_SIDE_LEFT && !(x >= m->desc.side_plane_x)) ||
                (m->desc.side == FM_SIDE_RIGHT && !(x <= m->desc.side_plane_x)))
                continue;
            int inside = 1;
            for (int c = 0; c < 3; c++)
                inside &= o[c] >= m->box_min[c] && o[c] <= m->box_max[c];
            if (!inside)
                continue;
            if (m->kind == FM_MUSCLE_ROTATION) {
                float w =
                    fm__falloff(fm__distance(m->origin, x, mesh->y[v], mesh->z[v]), m->radius);
                if (w > 0.0f)
                    fm__rotate(m, w * t * m->angle_per_unit, o);
                continue;
            }
            float d[3];
            fm__displacement(m, o[0], o[1], o[2], t, d);
            for (int c = 0; c < 3; c++)
                o[c] += d[c];
        }
    }
}

static void sequential_lists_miss_no_vertex_of_random_rigs(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    static float got[VERTICES * 3], want[VERTICES * 3];
    uint32_t seed = 12345u;
    float worst = 0.0f;
    for (int rig_index = 0; rig_index < 60; rig_index++) {
        enum { N = 8 };
        fm_muscle_desc ms[N];
        char names[N][16];
        float a[N];
        for (int i = 0; i < N; i++) {
            random_muscle(&seed, &ms[i], names[i], sizeof names[i], i);
            a[i] = uniform(&seed, -2.0f, 2.0f);
        }
        fm_muscles *layer = fm_test_layer(mesh, ms, N, FM_COMBINE_SEQUENTIAL);
        assert_int_equal(fm_muscles_evaluate(layer, a, N, got, 12), FM_OK);
        sequential_reference(layer, a, want);
        for (int k = 0; k < VERTICES * 3; k++)
            worst = fmaxf(worst, fabsf(got[k] - want[k]));
        fm_muscles_destroy(layer);
    }
    /* The same float operations on the same vertices: only a vertex the lists missed would
     * differ, by a visible amount. */
    print_message("60 random rigs: worst |library - reference| = %g\n", (double)worst);
    assert_true(worst < 1e-6f);
    fm_mesh_destroy(mesh);
}

static void range_evaluations_compose_to_the_full_frame(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    static float full[VERTICES * 3], parts[VERTICES * 3];
    const uint32_t cuts[] = {0, 1, 97, 98, 300, 301, 550, VERTICES};
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, mode);
        assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, full, 12), FM_OK);
        memset(parts, 0x7f, sizeof parts);
        for (size_t c = 0; c + 1 < COUNT_OF(cuts); c++) {
            assert_int_equal(
                fm_muscles_evaluate_range(layer, acts, MUSCLES, cuts[c], cuts[c + 1], parts, 12),
                FM_OK);
            /* Nothing past the range was written yet. */
            if (cuts[c + 1] < VERTICES) {
                uint32_t probe;
                memcpy(&probe, parts + 3 * cuts[c + 1], sizeof probe);
                assert_int_equal(probe, 0x7f7f7f7fu);
            }
        }
        assert_memory_equal(full, parts, sizeof full);
        /* An empty range writes nothing. */
        assert_int_equal(fm_muscles_evaluate_range(layer, acts, MUSCLES, 5, 5, parts, 12), FM_OK);
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void range_evaluation_writes_nothing_outside_its_range(void **state)
{
    (void)state;
    /* The rig's muscles list vertices around each of these ranges, so a kernel that started or
     * stopped at the wrong list entry would write outside the range; inside, it must match the
     * full frame bit for bit. */
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    static float full[VERTICES * 3], out[VERTICES * 3];
    enum { LAST = VERTICES - 1 };
    static const uint32_t ranges[][2] = {{0, 10}, {300, 325},  {312, 313},
                                         {5, 5},  {330, LAST}, {LAST, VERTICES}};
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, mode);
        assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, full, 12), FM_OK);
        for (size_t r = 0; r < COUNT_OF(ranges); r++) {
            uint32_t begin = ranges[r][0], end = ranges[r][1];
            memset(out, 0xab, sizeof out);
            assert_int_equal(fm_muscles_evaluate_range(layer, acts, MUSCLES, begin, end, out, 12),
                             FM_OK);
            for (uint32_t v = 0; v < VERTICES; v++) {
                if (v >= begin && v < end) {
                    assert_memory_equal(out + 3 * v, full + 3 * v, 3 * sizeof(float));
                    continue;
                }
                for (int c = 0; c < 3; c++) {
                    uint32_t bits;
                    memcpy(&bits, out + 3 * v + c, sizeof bits);
                    if (bits != 0xababababu)
                        print_message("range [%u, %u): vertex %u was written\n", (unsigned)begin,
                                      (unsigned)end, (unsigned)v);
                    assert_int_equal(bits, 0xababababu);
                }
            }
        }
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void interleaved_stride_writes_only_positions(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    static float packed[VERTICES * 3], wide[VERTICES * 8];
    fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, FM_COMBINE_ADDITIVE);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, packed, 12), FM_OK);
    memset(wide, 0x5a, sizeof wide);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, wide, 32), FM_OK);
    for (int v = 0; v < VERTICES; v++) {
        assert_memory_equal(wide + 8 * v, packed + 3 * v, 3 * sizeof(float));
        for (int k = 3; k < 8; k++) {
            uint32_t bits;
            memcpy(&bits, wide + 8 * v + k, sizeof bits);
            assert_int_equal(bits, 0x5a5a5a5au);
        }
    }
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

typedef struct job {
    const fm_muscles *layer;
    float acts[MUSCLES];
    float out[VERTICES * 3];
    fm_result result;
} job;

static void *run_job(void *arg)
{
    job *j = arg;
    for (int round = 0; round < 200 && j->result == FM_OK; round++)
        j->result = fm_muscles_evaluate(j->layer, j->acts, MUSCLES, j->out, 12);
    return NULL;
}

static void one_layer_evaluates_from_many_threads_at_once(void **state)
{
    (void)state;
    FM_REQUIRE_THREADS();
    enum { THREADS = 4 };
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    for (int mode = FM_COMBINE_ADDITIVE; mode <= FM_COMBINE_SEQUENTIAL; mode++) {
        fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, mode);
        static job jobs[THREADS];
        static float expected[THREADS][VERTICES * 3];
        pthread_t threads[THREADS];
        for (int t = 0; t < THREADS; t++) {
            jobs[t].layer = layer;
            jobs[t].result = FM_OK;
            for (int i = 0; i < MUSCLES; i++)
                jobs[t].acts[i] = acts[i] * (float)(t + 1) / THREADS;
            assert_int_equal(fm_muscles_evaluate(layer, jobs[t].acts, MUSCLES, expected[t], 12),
                             FM_OK);
        }
        for (int t = 0; t < THREADS; t++)
            assert_int_equal(pthread_create(&threads[t], NULL, run_job, &jobs[t]), 0);
        for (int t = 0; t < THREADS; t++) {
            pthread_join(threads[t], NULL);
            assert_int_equal(jobs[t].result, FM_OK);
            assert_memory_equal(jobs[t].out, expected[t], sizeof expected[t]);
        }
        fm_muscles_destroy(layer);
    }
    fm_mesh_destroy(mesh);
}

static void bad_evaluation_arguments_write_nothing(void **state)
{
    (void)state;
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, FM_COMBINE_ADDITIVE);
    static float out[VERTICES * 3], untouched[VERTICES * 3];
    memset(out, 0x33, sizeof out);
    memcpy(untouched, out, sizeof out);
    float nan_acts[MUSCLES], inf_acts[MUSCLES];
    memcpy(nan_acts, acts, sizeof acts);
    memcpy(inf_acts, acts, sizeof acts);
    nan_acts[MUSCLES - 1] = NAN;
    inf_acts[2] = -INFINITY;
    assert_int_equal(fm_muscles_evaluate(layer, nan_acts, MUSCLES, out, 12), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_muscles_evaluate(layer, inf_acts, MUSCLES, out, 12), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES - 1, out, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_evaluate(layer, NULL, MUSCLES, out, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, NULL, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_evaluate(NULL, acts, MUSCLES, out, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, out, 8), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, out, 14), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_muscles_evaluate_range(layer, acts, MUSCLES, 10, 9, out, 12),
                     FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_muscles_evaluate_range(layer, acts, MUSCLES, 0, VERTICES + 1, out, 12),
                     FM_ERR_INDEX_RANGE);
    assert_memory_equal(out, untouched, sizeof out);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

static void misaligned_output_is_rejected_with_nothing_written(void **state)
{
    (void)state;
    /* Positions are floats: a buffer that is not 4-byte aligned would be written misaligned.
     * Any of the three offsets past an aligned address is refused, in both forms of the call;
     * a bad stride is reported first. */
    fm_mesh *mesh = fm_test_grid(GRID, 0.25f);
    fm_muscle_desc ms[MUSCLES];
    rig(ms);
    fm_muscles *layer = fm_test_layer(mesh, ms, MUSCLES, FM_COMBINE_ADDITIVE);
    static float storage[VERTICES * 3 + 1];
    static unsigned char untouched[sizeof storage];
    memset(storage, 0x33, sizeof storage);
    memcpy(untouched, storage, sizeof storage);
    for (size_t offset = 1; offset < sizeof(float); offset++) {
        float *out = (float *)(void *)((unsigned char *)storage + offset);
        assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, out, 12), FM_ERR_MISALIGNED);
        assert_int_equal(fm_muscles_evaluate_range(layer, acts, MUSCLES, 3, 9, out, 12),
                         FM_ERR_MISALIGNED);
        assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, out, 13), FM_ERR_BAD_STRIDE);
    }
    assert_memory_equal(storage, untouched, sizeof storage);
    /* The aligned buffer works. */
    assert_int_equal(fm_muscles_evaluate(layer, acts, MUSCLES, storage + 1, 12), FM_OK);
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(zero_activation_gives_rest_pose_bit_exactly),
        cmocka_unit_test(zero_activation_keeps_negative_zeros_and_skips_rotations),
        cmocka_unit_test(additive_result_is_bit_identical_for_any_muscle_order),
        cmocka_unit_test(additive_displacement_is_the_sum_of_single_muscles),
        cmocka_unit_test(additive_displacement_muscles_are_linear_in_activation),
        cmocka_unit_test(symmetric_rig_gives_mirror_symmetric_frames),
        cmocka_unit_test(sequential_muscle_acts_on_previous_output),
        cmocka_unit_test(sequential_muscle_moves_vertices_pushed_into_its_reach),
        cmocka_unit_test(sequential_muscle_leaves_vertices_carried_out_of_its_box),
        cmocka_unit_test(sequential_reach_allows_for_float_rounding_of_earlier_moves),
        cmocka_unit_test(sequential_reach_covers_the_full_pull_of_a_pinch),
        cmocka_unit_test(sequential_reach_covers_a_sphincter_scaled_by_its_gain),
        cmocka_unit_test(sequential_reach_covers_a_sphincter_on_turned_axes),
        cmocka_unit_test(sequential_reach_covers_the_full_pull_of_a_waters_muscle),
        cmocka_unit_test(sequential_reach_covers_a_half_turn),
        cmocka_unit_test(sequential_reach_covers_negative_activations),
        cmocka_unit_test(sequential_reach_covers_muscles_with_disjoint_boxes),
        cmocka_unit_test(sequential_lists_miss_no_vertex_of_random_rigs),
        cmocka_unit_test(range_evaluations_compose_to_the_full_frame),
        cmocka_unit_test(range_evaluation_writes_nothing_outside_its_range),
        cmocka_unit_test(interleaved_stride_writes_only_positions),
        cmocka_unit_test(one_layer_evaluates_from_many_threads_at_once),
        cmocka_unit_test(bad_evaluation_arguments_write_nothing),
        cmocka_unit_test(misaligned_output_is_rejected_with_nothing_written),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
