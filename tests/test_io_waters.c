/* Tests of the geoface loaders (lib/geoface/io_waters.c) and activation tables
 * (lib/geoface/activation_table.c), including parity with the output of geoface itself. */
#define FM_EXPERIMENTAL /* the geoface functions are experimental */
#include "fm_test.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "text.h"

#define GEOFACE_VERTICES 478u
#define GEOFACE_TRIANGLES 882u
#define GEOFACE_MUSCLES 18u
#define GEOFACE_EXPRESSIONS 6u

/* ---- helpers ----------------------------------------------------------------------------- */

/* A loader descriptor for `mode` and `allocator` (NULL: malloc/free). */
static fm_waters_desc waters_desc(int32_t mode, const fm_allocator *allocator)
{
    fm_waters_desc d;
    fm_waters_desc_default(&d);
    d.mode = mode;
    d.allocator = allocator;
    return d;
}

static uint32_t muscle_count(const fm_muscles *muscles)
{
    return fm_test_muscles_info(muscles).muscle_count;
}

/* Muscle i as built (the test fails on an error). */
static fm_muscle_desc built(const fm_muscles *muscles, uint32_t i)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
    assert_int_equal(fm_muscles_get_muscle(muscles, i, &d, NULL), FM_OK);
    return d;
}

static fm_activation_table_info table_info(const fm_activation_table *table)
{
    fm_activation_table_info info = {sizeof info, 0, 0};
    assert_int_equal(fm_activation_table_get_info(table, &info), FM_OK);
    return info;
}

/* Row r's name and values (the test fails on an error). */
static const char *row_name(const fm_activation_table *table, uint32_t r)
{
    const char *name = NULL;
    const float *values = NULL;
    assert_int_equal(fm_activation_table_get_row(table, r, &name, &values), FM_OK);
    return name;
}

static const float *row_values(const fm_activation_table *table, uint32_t r)
{
    const char *name = NULL;
    const float *values = NULL;
    assert_int_equal(fm_activation_table_get_row(table, r, &name, &values), FM_OK);
    return values;
}

/* Writes `size` bytes to a file in the test output folder and returns its path (static buffer
 * per slot 0..3). */
static const char *write_temp(int slot, const char *name, const char *text, size_t size)
{
    static char paths[4][1024];
    char *path = paths[slot & 3];
    snprintf(path, sizeof paths[0], "%s/waters_test_%s", FM_TEST_OUT_DIR, name);
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, size, f), size);
    assert_int_equal(fclose(f), 0);
    return path;
}

static const char *write_text(int slot, const char *name, const char *text)
{
    return write_temp(slot, name, text, strlen(text));
}

static fm_mesh *load_geoface_face(void)
{
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r = fm_waters_load_face(fm_test_facedata(0, "waters/faceline.dat"),
                                      fm_test_facedata(1, "waters/index.dat"), NULL, &mesh, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_non_null(mesh);
    return mesh;
}

static fm_muscles *load_geoface_muscles(const fm_mesh *mesh, int32_t mode)
{
    fm_muscles *muscles = NULL;
    fm_error err;
    fm_waters_desc d = waters_desc(mode, NULL);
    fm_result r =
        fm_waters_load_muscles(mesh, fm_test_facedata(2, "waters/muscle.dat"), &d, &muscles, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_non_null(muscles);
    return muscles;
}

static fm_activation_table *load_geoface_expressions(uint32_t width)
{
    fm_activation_table *table = NULL;
    fm_error err;
    fm_result r = fm_waters_load_expressions(fm_test_facedata(3, "waters/expression-macros.dat"),
                                             width, NULL, &table, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_non_null(table);
    return table;
}

/* Rest positions of a mesh as x, y, z floats; free() the result. */
static float *positions_of(const fm_mesh *mesh)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *p = malloc(sizeof(float) * 3 * (n ? n : 1));
    assert_non_null(p);
    assert_int_equal(fm_mesh_get_positions(mesh, p, 12), FM_OK);
    return p;
}

/* Largest |a - b| over n x, y, z triples; *out_vertex receives where it is. */
static double worst_difference(const float *a, const float *b, uint32_t n, uint32_t *out_vertex)
{
    double worst = 0.0;
    *out_vertex = 0;
    for (uint32_t i = 0; i < n; i++)
        for (int c = 0; c < 3; c++) {
            double d = fabs((double)a[3 * i + c] - (double)b[3 * i + c]);
            if (d > worst) {
                worst = d;
                *out_vertex = i;
            }
        }
    return worst;
}

/* ---- the face ---------------------------------------------------------------------------- */

/* rest.obj prints %g: at most 6 significant digits of values under 10, so a rounding error
 * up to 5e-6; 1e-5 allows that and nothing more. */
#define REST_TOLERANCE 1e-5

static void geoface_face_equals_golden_rest_obj(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = load_geoface_face();
    fm_mesh *golden = NULL;
    fm_error err;
    fm_result r = fm_obj_load(fm_test_facedata(0, "waters/golden/rest.obj"), NULL, &golden, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);

    fm_mesh_info info = fm_test_mesh_info(mesh), golden_info = fm_test_mesh_info(golden);
    assert_int_equal(info.vertex_count, GEOFACE_VERTICES);
    assert_int_equal(info.polygon_count, GEOFACE_TRIANGLES);
    assert_int_equal(golden_info.vertex_count, GEOFACE_VERTICES);
    assert_int_equal(golden_info.polygon_count, GEOFACE_TRIANGLES);
    assert_int_equal(info.index_count, 3 * GEOFACE_TRIANGLES);
    assert_int_equal(golden_info.index_count, 3 * GEOFACE_TRIANGLES);
    for (uint32_t p = 0; p < GEOFACE_TRIANGLES; p++) {
        uint32_t first = info.polygon_first[p], size = info.polygon_first[p + 1] - first;
        assert_int_equal(size, 3);
        assert_int_equal(first, 3 * p);
    }
    const uint32_t *ours = info.indices, *theirs = golden_info.indices;
    for (uint32_t k = 0; k < 3 * GEOFACE_TRIANGLES; k++)
        assert_int_equal(ours[k], theirs[k]);

    float *a = positions_of(mesh), *b = positions_of(golden);
    uint32_t at;
    double worst = worst_difference(a, b, GEOFACE_VERTICES, &at);
    print_message("rest positions: worst |difference| %.3g at vertex %u\n", worst, (unsigned)at);
    assert_true(worst < REST_TOLERANCE);
    free(a);
    free(b);
    fm_mesh_destroy(golden);
    fm_mesh_destroy(mesh);
}

/* Independent of any golden file: triangle 2k + 1 is triangle 2k under x -> -x with its first
 * two corners swapped, exactly (negation is exact in floating point). */
static void geoface_face_alternates_triangles_and_their_mirror_images(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = load_geoface_face();
    float *p = positions_of(mesh);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const uint32_t *idx = info.indices;
    for (uint32_t t = 0; t + 1 < info.polygon_count; t += 2) {
        const uint32_t *orig = idx + 3 * t, *mirror = orig + 3;
        const uint32_t pairs[3][2] = {
            {orig[1], mirror[0]}, {orig[0], mirror[1]}, {orig[2], mirror[2]}};
        for (int k = 0; k < 3; k++) {
            const float *o = p + 3 * pairs[k][0], *m = p + 3 * pairs[k][1];
            assert_float_exact(o[0], -m[0]);
            assert_float_exact(o[1], m[1]);
            assert_float_exact(o[2], m[2]);
        }
    }
    /* The half face has x <= 0, so the first corner of every original triangle does too. */
    for (uint32_t t = 0; t < info.polygon_count; t += 2)
        assert_true(p[3 * idx[3 * t]] <= 0.0f);
    free(p);
    fm_mesh_destroy(mesh);
}

/* Worked by hand from tests/data/waters_small_*.dat: vertex 1 is written -0.000, so its mirror
 * (+0) must weld to it; vertex 6 is used by no triangle and must be dropped. */
static void small_face_welds_mirrored_centreline_and_numbers_by_first_use(void **state)
{
    (void)state;
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r =
        fm_waters_load_face(FM_TEST_DATA_DIR "/waters_small_faceline.dat",
                            FM_TEST_DATA_DIR "/waters_small_index.dat", NULL, &mesh, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    static const float expect_xyz[8][3] = {{0, 0, 0},  {0, 1, 0}, {-1, 1, 0}, {1, 1, 0},
                                           {-1, 0, 0}, {1, 0, 0}, {-2, 0, 0}, {2, 0, 0}};
    /* (1 2 3), its mirror, (1 3 4), its mirror, the marked triangle (4 3 5), its mirror. */
    static const uint32_t expect_idx[18] = {0, 1, 2, 1, 0, 3, 0, 2, 4, 3, 0, 5, 4, 2, 6, 3, 5, 7};
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.vertex_count, 8);
    assert_int_equal(info.polygon_count, 6);
    float *p = positions_of(mesh);
    for (int i = 0; i < 8; i++)
        for (int c = 0; c < 3; c++)
            assert_float_exact(p[3 * i + c], expect_xyz[i][c]);
    const uint32_t *idx = info.indices;
    for (int k = 0; k < 18; k++)
        assert_int_equal(idx[k], expect_idx[k]);
    free(p);
    fm_mesh_destroy(mesh);
}

/* 64 vertices on the line x = 1, y = 0 and their 64 mirror images at x = -1 differ only in z
 * from their neighbours: however the welder's table collides, all 128 must stay apart. */
static void face_weld_keeps_points_that_differ_only_in_z(void **state)
{
    (void)state;
    enum { N = 64 };
    static char faceline[N * 16 + 16], index[N * 24 + 16];
    size_t a = (size_t)snprintf(faceline, sizeof faceline, "%d\n", N);
    for (int i = 0; i < N; i++)
        a += (size_t)snprintf(faceline + a, sizeof faceline - a, "1 0 %d\n", i);
    size_t b = (size_t)snprintf(index, sizeof index, "%d\n", N - 2);
    for (int i = 1; i + 2 <= N; i++)
        b += (size_t)snprintf(index + b, sizeof index - b, "1000 %d %d %d\n", i, i + 1, i + 2);
    assert_in_range(a, 0, sizeof faceline - 1);
    assert_in_range(b, 0, sizeof index - 1);
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r = fm_waters_load_face(write_text(0, "column_faceline.dat", faceline),
                                      write_text(1, "column_index.dat", index), NULL, &mesh, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.vertex_count, 2 * N);
    assert_int_equal(info.polygon_count, 2 * (N - 2));
    fm_mesh_destroy(mesh);
}

/* ---- muscles ----------------------------------------------------------------------------- */

/* Values typed from muscle.dat's first record; the parser rounds decimals to the nearest
 * float as the compiler does, so they compare exactly. */
static void geoface_muscles_take_head_tail_and_falloff_from_muscle_dat(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = load_geoface_face();
    fm_muscles *muscles = load_geoface_muscles(mesh, FM_COMBINE_SEQUENTIAL);
    fm_muscles_info info = fm_test_muscles_info(muscles);
    assert_int_equal(info.muscle_count, GEOFACE_MUSCLES);
    assert_int_equal(info.mode, FM_COMBINE_SEQUENTIAL);
    assert_string_equal(built(muscles, 0).name, "L_Zygomatic_Major");
    assert_string_equal(built(muscles, 4).name, "Left_Frontalis_Inner");
    assert_string_equal(built(muscles, 17).name, "Right_Secondary_Frontalis");
    fm_muscle_desc d = built(muscles, 0);
    assert_int_equal(d.kind, FM_MUSCLE_WATERS);
    assert_float_exact(d.origin[0], -1.57f);
    assert_float_exact(d.origin[1], -2.221f);
    assert_float_exact(d.origin[2], 7.82f);
    assert_float_exact(d.target[0], -3.805f);
    assert_float_exact(d.target[1], 0.868f);
    assert_float_exact(d.target[2], 6.6f);
    assert_float_exact(d.fall_start, 0.1f);
    assert_float_exact(d.fall_end, 4.8f);
    assert_float_exact(d.zone_degrees, 45.0f);
    assert_float_exact(d.min_activation, -10.0f);
    assert_float_exact(d.max_activation, 10.0f);
    d = built(muscles, 14);
    assert_float_exact(d.origin[0], -1.17f);
    assert_float_exact(d.target[0], 0.0f);
    assert_float_exact(d.fall_start, 0.5f);
    assert_float_exact(d.fall_end, 3.0f);
    fm_muscles_destroy(muscles);
    fm_mesh_destroy(mesh);
}

/* Names are the rest of their line, trimmed; CRLF line ends and blank lines are accepted. */
static void muscle_names_are_trimmed_lines_and_crlf_is_accepted(void **state)
{
    (void)state;
    fm_mesh *grid = fm_test_grid(8, 0.25f);
    assert_non_null(grid);
    const char *path = write_text(0, "crlf_muscle.dat",
                                  "2\r\n\r\n  Left brow raiser \t\r\n0 0 1\r\n0 0 0\r\n"
                                  "0.1 2 45 1\r\n\r\n\r\nJaw\r\n0.5 0 1\r\n0.5 0 0\r\n0 2 30 1");
    fm_muscles *muscles = NULL;
    fm_error err;
    fm_waters_desc additive = waters_desc(FM_COMBINE_ADDITIVE, NULL);
    fm_result r = fm_waters_load_muscles(grid, path, &additive, &muscles, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_int_equal(muscle_count(muscles), 2);
    assert_string_equal(built(muscles, 0).name, "Left brow raiser");
    assert_string_equal(built(muscles, 1).name, "Jaw");
    fm_muscle_desc d = built(muscles, 1);
    assert_float_exact(d.origin[0], 0.5f);
    assert_float_exact(d.zone_degrees, 30.0f);
    assert_float_exact(d.fall_end, 2.0f);
    fm_muscles_destroy(muscles);
    fm_mesh_destroy(grid);
}

/* ---- parity with geoface ------------------------------------------------------------------- */

/* geoface computes cos and sqrt in double and stores floats; the library works in float. Over
 * a face about 17 units tall that leaves differences of a few float ulps (~1e-6); golden files
 * print 7 significant digits (+-5e-7). The README's bound for a correct float implementation
 * is "well below 1e-4". */
#define PARITY_TOLERANCE 1e-4

typedef struct parity_case {
    char label[96];
    double worst;
    uint32_t vertex;
    float ours[3], theirs[3];
} parity_case;

/* Evaluates `muscles` at `activations` and measures the difference to a golden file. */
static void measure(const fm_muscles *muscles, const float *activations, const char *golden_rel,
                    float *out, parity_case *c)
{
    fm_muscles_info info = fm_test_muscles_info(muscles);
    uint32_t n = fm_test_mesh_info(info.mesh).vertex_count;
    assert_int_equal(fm_muscles_evaluate(muscles, activations, info.muscle_count, out, 12), FM_OK);
    fm_mesh *golden = NULL;
    fm_error err;
    fm_result r = fm_obj_load(fm_test_facedata(0, golden_rel), NULL, &golden, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_int_equal(fm_test_mesh_info(golden).vertex_count, n);
    float *g = positions_of(golden);
    c->worst = worst_difference(out, g, n, &c->vertex);
    memcpy(c->ours, out + 3 * c->vertex, sizeof c->ours);
    memcpy(c->theirs, g + 3 * c->vertex, sizeof c->theirs);
    free(g);
    fm_mesh_destroy(golden);
}

static void report(const parity_case *cases, size_t count)
{
    for (size_t i = 0; i < count; i++)
        print_message("%-44s worst |difference| %.3g at vertex %u\n", cases[i].label,
                      cases[i].worst, (unsigned)cases[i].vertex);
    for (size_t i = 0; i < count; i++)
        if (!(cases[i].worst < PARITY_TOLERANCE))
            print_message("%s: vertex %u is (%.7g, %.7g, %.7g), geoface has (%.7g, %.7g, %.7g)\n",
                          cases[i].label, (unsigned)cases[i].vertex, (double)cases[i].ours[0],
                          (double)cases[i].ours[1], (double)cases[i].ours[2],
                          (double)cases[i].theirs[0], (double)cases[i].theirs[1],
                          (double)cases[i].theirs[2]);
    for (size_t i = 0; i < count; i++)
        assert_true(cases[i].worst < PARITY_TOLERANCE);
}

/* Each muscle alone at 1.0, from rest, equals geoface's muscle_NN_<name>.obj, in sequential
 * mode and in additive mode (one muscle: the modes must agree). */
static void geoface_single_muscles_match_golden_in_both_modes(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = load_geoface_face();
    fm_muscles *seq = load_geoface_muscles(mesh, FM_COMBINE_SEQUENTIAL);
    fm_muscles *add = load_geoface_muscles(mesh, FM_COMBINE_ADDITIVE);
    assert_int_equal(muscle_count(seq), GEOFACE_MUSCLES);
    float *out = malloc(sizeof(float) * 3 * GEOFACE_VERTICES);
    assert_non_null(out);
    parity_case cases[2 * GEOFACE_MUSCLES];
    for (uint32_t m = 0; m < GEOFACE_MUSCLES; m++) {
        float act[GEOFACE_MUSCLES] = {0};
        act[m] = 1.0f;
        char rel[256];
        snprintf(rel, sizeof rel, "waters/golden/muscle_%02u_%s.obj", (unsigned)m,
                 built(seq, m).name);
        snprintf(cases[2 * m].label, sizeof cases[0].label, "sequential %02u %s", (unsigned)m,
                 built(seq, m).name);
        snprintf(cases[2 * m + 1].label, sizeof cases[0].label, "additive   %02u %s", (unsigned)m,
                 built(add, m).name);
        measure(seq, act, rel, out, &cases[2 * m]);
        measure(add, act, rel, out, &cases[2 * m + 1]);
    }
    report(cases, 2 * GEOFACE_MUSCLES);
    free(out);
    fm_muscles_destroy(add);
    fm_muscles_destroy(seq);
    fm_mesh_destroy(mesh);
}

/* Each expression of expression-macros.dat, all 18 muscles applied in place in file order,
 * equals geoface's expr_<Name>.obj. */
static void geoface_expressions_match_golden_in_sequential_mode(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = load_geoface_face();
    fm_muscles *seq = load_geoface_muscles(mesh, FM_COMBINE_SEQUENTIAL);
    fm_activation_table *table = load_geoface_expressions(muscle_count(seq));
    assert_int_equal(table_info(table).row_count, GEOFACE_EXPRESSIONS);
    float *out = malloc(sizeof(float) * 3 * GEOFACE_VERTICES);
    assert_non_null(out);
    parity_case cases[GEOFACE_EXPRESSIONS];
    for (uint32_t e = 0; e < GEOFACE_EXPRESSIONS; e++) {
        char rel[256];
        snprintf(rel, sizeof rel, "waters/golden/expr_%s.obj", row_name(table, e));
        snprintf(cases[e].label, sizeof cases[0].label, "expression %s", row_name(table, e));
        measure(seq, row_values(table, e), rel, out, &cases[e]);
    }
    report(cases, GEOFACE_EXPRESSIONS);
    free(out);
    fm_activation_table_destroy(table);
    fm_muscles_destroy(seq);
    fm_mesh_destroy(mesh);
}

static void geoface_face_stays_symmetric_under_symmetric_activations(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    /* muscle.dat lists each muscle beside its mirror image (x negated), so equal activations
     * for each pair must give a frame that is its own mirror image. Each vertex's mirror is
     * found by exact rest position (the loader mirrors exactly). */
    fm_mesh *mesh = load_geoface_face();
    fm_muscles *add = load_geoface_muscles(mesh, FM_COMBINE_ADDITIVE);
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *rest = malloc(sizeof(float) * 3 * n), *out = malloc(sizeof(float) * 3 * n);
    uint32_t *mirror = malloc(sizeof(uint32_t) * n);
    assert_non_null(rest);
    assert_non_null(out);
    assert_non_null(mirror);
    fm_mesh_get_positions(mesh, rest, 12);
    for (uint32_t v = 0; v < n; v++) {
        mirror[v] = UINT32_MAX;
        for (uint32_t w = 0; w < n; w++)
            if (rest[3 * w] == -rest[3 * v] && rest[3 * w + 1] == rest[3 * v + 1] &&
                rest[3 * w + 2] == rest[3 * v + 2])
                mirror[v] = w;
        assert_int_not_equal(mirror[v], UINT32_MAX);
    }
    float a[GEOFACE_MUSCLES];
    for (uint32_t m = 0; m < COUNT_OF(a); m++)
        a[m] = 0.4f + 0.1f * (float)(m / 2); /* pairs share a value */
    assert_int_equal(fm_muscles_evaluate(add, a, COUNT_OF(a), out, 12), FM_OK);
    float worst = 0.0f, moved = 0.0f;
    for (uint32_t v = 0; v < n; v++) {
        const float *p = out + 3 * v, *q = out + 3 * mirror[v];
        worst =
            fmaxf(worst, fmaxf(fabsf(p[0] + q[0]), fmaxf(fabsf(p[1] - q[1]), fabsf(p[2] - q[2]))));
        moved = fmaxf(moved, fabsf(p[1] - rest[3 * v + 1]));
    }
    print_message("symmetric activations: mirror error %.3g, largest move %.3g\n", (double)worst,
                  (double)moved);
    assert_true(moved > 0.1f);
    /* 1e-5 of the face's height (about 17 units); mirrored sums may round differently. */
    assert_true(worst < 1.7e-4f);
    free(mirror);
    free(out);
    free(rest);
    fm_muscles_destroy(add);
    fm_mesh_destroy(mesh);
}

/* ---- the expression table ------------------------------------------------------------------ */

/* Values typed from the file's Happiness row; decimal-to-float rounding matches the
 * compiler's, so they compare exactly. */
static void geoface_expression_table_has_six_rows_of_eighteen(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_activation_table *table = load_geoface_expressions(GEOFACE_MUSCLES);
    fm_activation_table_info info = table_info(table);
    assert_int_equal(info.row_count, 6);
    assert_int_equal(info.width, 18);
    static const char *const names[6] = {"Happiness", "Anger", "Surprise",
                                         "Sadness",   "Fear",  "Disgust"};
    for (uint32_t r = 0; r < 6; r++) {
        assert_string_equal(row_name(table, r), names[r]);
        uint32_t found = 99;
        assert_int_equal(fm_activation_table_find(table, names[r], &found), FM_OK);
        assert_int_equal(found, r);
    }
    static const float happiness[18] = {1.10f, 1.00f, 0.00f, 0.00f, 0.80f, 0.90f,
                                        0.20f, 0.20f, 0.10f, 0.30f, 0,     0,
                                        0,     0,     0,     0,     0,     0};
    const float *row = row_values(table, 0);
    assert_non_null(row);
    for (int k = 0; k < 18; k++)
        assert_float_exact(row[k], happiness[k]);
    /* Disgust's last line: "Left_Secondary_Frontalis 0.00 Right_Secondary_Frontalis 0.00";
     * its Right_Labi_Nasi (value 12, after a double tab in the file) is 2.00. */
    const float *disgust = row_values(table, 5);
    assert_float_exact(disgust[0], 0.80f);
    assert_float_exact(disgust[11], 2.00f);
    assert_float_exact(disgust[17], 0.0f);
    fm_activation_table_destroy(table);
}

static void activation_table_queries_reject_bad_arguments(void **state)
{
    (void)state;
    const char *path = write_text(0, "two_rows.dat", "2\nSmile\nx 1\nFrown\nx -1\n");
    fm_activation_table *table = NULL;
    assert_int_equal(fm_waters_load_expressions(path, 1, NULL, &table, NULL), FM_OK);
    uint32_t row = 7;
    assert_int_equal(fm_activation_table_find(table, "smile", &row), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_activation_table_find(table, "Smil", &row), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_activation_table_find(table, "Smile ", &row), FM_ERR_NOT_FOUND);
    assert_int_equal(row, 7);
    assert_int_equal(fm_activation_table_find(table, NULL, &row), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_activation_table_find(table, "Smile", NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_activation_table_find(NULL, "Smile", &row), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_activation_table_find(table, "Frown", &row), FM_OK);
    assert_int_equal(row, 1);
    /* A bad row or table, or nowhere to write, writes nothing. */
    const char *name = "unchanged";
    const float *values = NULL;
    assert_int_equal(fm_activation_table_get_row(table, 2, &name, &values), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_activation_table_get_row(NULL, 0, &name, &values), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_activation_table_get_row(table, 0, NULL, &values), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_activation_table_get_row(table, 0, &name, NULL), FM_ERR_INVALID_ARG);
    assert_string_equal(name, "unchanged");
    assert_null(values);
    fm_activation_table_info info = {sizeof info, 0, 0};
    assert_int_equal(fm_activation_table_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_activation_table_get_info(table, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(info.row_count, 0);
    assert_float_exact(row_values(table, 1)[0], -1.0f);
    fm_activation_table_destroy(table);
    fm_activation_table_destroy(NULL);
}

/* Pairs may be split by any whitespace, names are trimmed lines, CRLF is fine, and the pairs'
 * own names are not checked (geoface's file says Left_ where muscle.dat says L_). */
static void expression_pairs_are_free_form_and_matched_by_order(void **state)
{
    (void)state;
    const char *path = write_text(0, "free_form.dat",
                                  "2\n  Smile wide \t\r\nanything 1.5\tother\n-2\n\n\nFrown\n"
                                  "x\n0\n\ny   0.25");
    fm_activation_table *table = NULL;
    fm_error err;
    fm_result r = fm_waters_load_expressions(path, 2, NULL, &table, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_int_equal(table_info(table).row_count, 2);
    assert_string_equal(row_name(table, 0), "Smile wide");
    assert_string_equal(row_name(table, 1), "Frown");
    const float *a = row_values(table, 0), *b = row_values(table, 1);
    assert_float_exact(a[0], 1.5f);
    assert_float_exact(a[1], -2.0f);
    assert_float_exact(b[0], 0.0f);
    assert_float_exact(b[1], 0.25f);
    fm_activation_table_destroy(table);
}

/* ---- malformed input --------------------------------------------------------------------- */

typedef struct bad_file {
    const char *text;
    size_t size; /* 0: strlen(text) */
    fm_result code;
    uint32_t line, column;
    const char *needle; /* must appear in the message */
} bad_file;

static void check_error(const bad_file *b, const char *path, fm_result r, const fm_error *err)
{
    if (r != b->code || err->line != b->line || err->column != b->column ||
        !strstr(err->message, b->needle))
        print_message("input %s\n  got %d %u:%u \"%s\"\n  expected %d %u:%u with \"%s\"\n", b->text,
                      (int)r, (unsigned)err->line, (unsigned)err->column, err->message,
                      (int)b->code, (unsigned)b->line, (unsigned)b->column, b->needle);
    assert_int_equal(r, b->code);
    assert_int_equal(err->code, b->code);
    assert_int_equal(err->line, b->line);
    assert_int_equal(err->column, b->column);
    assert_non_null(strstr(err->message, b->needle));
    /* Parse errors lead with path:line:column. */
    char prefix[1200];
    snprintf(prefix, sizeof prefix, "%s:%u:%u: ", path, (unsigned)b->line, (unsigned)b->column);
    assert_memory_equal(err->message, prefix, strlen(prefix));
}

static size_t size_of(const bad_file *b) { return b->size ? b->size : strlen(b->text); }

static void malformed_faceline_fails_with_code_and_position(void **state)
{
    (void)state;
    static const bad_file cases[] = {
        {"3\n0 0 0\n-1 0 0\n", 0, FM_ERR_PARSE, 4, 1,
         "expected the x coordinate of vertex 3 (a number), found end of file"},
        {"2\n0 0 0 x\n-1 0 0\n", 0, FM_ERR_PARSE, 2, 7, "expected end of line, found \"x\""},
        {"1\n0 0\n", 0, FM_ERR_PARSE, 2, 4,
         "the z coordinate of vertex 1 (a number), found end of line"},
        {"1\n0 0 0\n1 1 1\n", 0, FM_ERR_PARSE, 3, 1, "expected end of file after 1 vertices"},
        {"abc\n", 0, FM_ERR_PARSE, 1, 1,
         "expected the vertex count (a whole number), found \"abc\""},
        {"-2\n", 0, FM_ERR_PARSE, 1, 1, "found \"-2\""},
        {"2 3\n", 0, FM_ERR_PARSE, 1, 3, "expected end of line"},
        {"0\n", 0, FM_ERR_NO_VERTICES, 1, 1, "at least 1"},
        {"", 0, FM_ERR_PARSE, 1, 1, "found end of file"},
        {"1\n0 1e39 0\n", 0, FM_ERR_NOT_FINITE, 2, 3, "(a finite number), found \"1e39\""},
        {"1\n0 0 nan\n", 0, FM_ERR_NOT_FINITE, 2, 5, "found \"nan\""},
        {"1\n-inf 0 0\n", 0, FM_ERR_NOT_FINITE, 2, 1, "found \"-inf\""},
        {"1\n0 0 0/1\n", 0, FM_ERR_PARSE, 2, 5, "found \"0/1\""},
        {"1\n0 0\0 0\n", 8, FM_ERR_PARSE, 2, 3, "the y coordinate"},
        {"1\n0,5 0 0\n", 0, FM_ERR_PARSE, 2, 1, "found \"0,5\""},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        const char *path = write_temp(0, "bad_faceline.dat", cases[i].text, size_of(&cases[i]));
        int sentinel;
        fm_mesh *mesh = (fm_mesh *)(void *)&sentinel; /* the loader must reset it to NULL */
        fm_error err;
        fm_result r = fm_waters_load_face(path, FM_TEST_DATA_DIR "/waters_small_index.dat", NULL,
                                          &mesh, &err);
        assert_null(mesh);
        check_error(&cases[i], path, r, &err);
    }
    /* A well-formed finite number one byte longer than the text cursor takes is refused for
     * its length: a parse error, not "not finite". */
    char longer[FM_TEXT_NUMBER_MAX + 16];
    memcpy(longer, "1\n0.", 4);
    memset(longer + 4, '0', FM_TEXT_NUMBER_MAX - 2);
    strcpy(longer + FM_TEXT_NUMBER_MAX + 2, "1 0 0\n"); /* "0.", zeros, "1": 401 bytes */
    const char *needle = "the x coordinate of vertex 1 (a number), found \"0.000";
    const bad_file overlong = {longer, 0, FM_ERR_PARSE, 2, 1, needle};
    const char *path = write_text(0, "long_faceline.dat", longer);
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r =
        fm_waters_load_face(path, FM_TEST_DATA_DIR "/waters_small_index.dat", NULL, &mesh, &err);
    assert_null(mesh);
    check_error(&overlong, path, r, &err);
}

static void malformed_index_fails_with_code_and_position(void **state)
{
    (void)state;
    static const bad_file cases[] = {
        {"1\n0 1 2 3\n", 0, FM_ERR_INDEX_RANGE, 2, 1,
         "expected a vertex index from 1 to 6, found \"0\""},
        {"1\n1 2 3 9\n", 0, FM_ERR_INDEX_RANGE, 2, 7, "from 1 to 6, found \"9\""},
        {"1\n1000 2 7 3\n", 0, FM_ERR_INDEX_RANGE, 2, 8, "found \"7\""},
        {"1\n1 2 -3 4\n", 0, FM_ERR_INDEX_RANGE, 2, 5, "found \"-3\""},
        /* Only exactly 1000 marks a triangle; 1001 is a vertex index like any other. */
        {"1\n1001 1 2 3\n", 0, FM_ERR_INDEX_RANGE, 2, 1, "from 1 to 6, found \"1001\""},
        {"2\n1 2 3 4\n", 0, FM_ERR_PARSE, 3, 1,
         "expected index 1 of polygon 2 (a whole number), found end of file"},
        {"1\n1 2 3\n", 0, FM_ERR_PARSE, 2, 6,
         "index 4 of polygon 1 (a whole number), found end of line"},
        {"1\n1 2 3 4 5\n", 0, FM_ERR_PARSE, 2, 9, "expected end of line, found \"5\""},
        {"1\n1 2.5 3 4\n", 0, FM_ERR_PARSE, 2, 3, "found \"2.5\""},
        {"1\n1 2 3 4\n1 2 3 4\n", 0, FM_ERR_PARSE, 3, 1, "end of file after 1 polygons"},
        {"0\n", 0, FM_ERR_NO_VERTICES, 1, 1, "at least 1"},
        {"1\n1 2 2 3\n", 0, FM_ERR_DEGENERATE, 2, 1, "found vertices 1 2 2"},
        {"2\n1 2 3 4\n  1000 3 3 5\n", 0, FM_ERR_DEGENERATE, 3, 3, "found vertices 3 3 5"},
        {"1\n1000 1 2 2\n", 0, FM_ERR_DEGENERATE, 2, 1, "fewer than 3 distinct"},
        {"99999999999999999999\n", 0, FM_ERR_PARSE, 1, 1, "the polygon count (a whole number)"},
        {"1000000000\n", 0, FM_ERR_TOO_LARGE, 1, 1, "the polygon count of at most"},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        const char *path = write_temp(0, "bad_index.dat", cases[i].text, size_of(&cases[i]));
        fm_mesh *mesh = NULL;
        fm_error err;
        fm_result r = fm_waters_load_face(FM_TEST_DATA_DIR "/waters_small_faceline.dat", path, NULL,
                                          &mesh, &err);
        assert_null(mesh);
        check_error(&cases[i], path, r, &err);
    }
    /* Distinct indices, one position: welding makes the triangle degenerate. */
    const char *faceline = write_text(1, "twin_faceline.dat", "3\n0 0 0\n-1 0 0\n-1 0 0\n");
    const char *index = write_text(2, "twin_index.dat", "1\n\n1000 1 2 3\n");
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r = fm_waters_load_face(faceline, index, NULL, &mesh, &err);
    const bad_file twin = {"", 0, FM_ERR_DEGENERATE, 3, 1, "found vertices 1 2 3"};
    assert_null(mesh);
    check_error(&twin, index, r, &err);
}

/* Muscles over a small grid: errors of the file and, passed through with the muscle's line,
 * errors of fm_muscles_create. */
static void malformed_muscles_fail_with_code_and_position(void **state)
{
    (void)state;
    static const bad_file cases[] = {
        {"2\nm\n0 0 1\n0 0 0\n0.1 2 45 1\n", 0, FM_ERR_PARSE, 6, 1,
         "expected the name of muscle 2, found end of file"},
        {"1\nm\n0 0\n0 0 0\n0.1 2 45 1\n", 0, FM_ERR_PARSE, 3, 4,
         "expected the head z of muscle 1 (m) (a number), found end of line"},
        {"1\nm\n0 0 1\n0 0 0 0\n0.1 2 45 1\n", 0, FM_ERR_PARSE, 4, 7, "expected end of line"},
        {"1\nm\n0 0 1\n0 0 0\n0.1 2 45\n", 0, FM_ERR_PARSE, 5, 9,
         "the clamp of muscle 1 (m) (a number), found end of line"},
        {"1\nm\n0 0 1\n0 0 0\n0.1 2 45 1 7\n", 0, FM_ERR_PARSE, 5, 12, "found \"7\""},
        {"1\nm\n0 0 1\n0 0 0\n0.1 inf 45 1\n", 0, FM_ERR_NOT_FINITE, 5, 5, "fall end"},
        {"1\nm\n0 0 1\n0 0 0\n0.1 2 45 1\nx\n", 0, FM_ERR_PARSE, 6, 1,
         "expected end of file after 1 muscles, found \"x\""},
        {"1\nab\0c\n0 0 1\n0 0 0\n0.1 2 45 1\n", 30, FM_ERR_PARSE, 2, 3, "NUL byte"},
        {"one\n", 0, FM_ERR_PARSE, 1, 1, "the muscle count (a whole number), found \"one\""},
        /* From fm_muscles_create, pinned to the muscle's name line. */
        {"1\n  m\n0 0 1\n0 0 0\n2 1 45 1\n", 0, FM_ERR_RANGE, 2, 3, "fall_start"},
        {"1\nm\n0 0 1\n0 0 0\n0.1 2 90 1\n", 0, FM_ERR_RANGE, 2, 1, "zone"},
        {"1\nm\n0 0 1\n0 0 1\n0.1 2 45 1\n", 0, FM_ERR_RANGE, 2, 1, "coincide"},
        {"2\na\n0 0 1\n0 0 0\n0.1 2 45 1\n\na\n0 1 1\n0 0 0\n0.1 2 45 1\n", 0,
         FM_ERR_DUPLICATE_NAME, 7, 1, "both named 'a'"},
    };
    fm_mesh *grid = fm_test_grid(8, 0.25f);
    assert_non_null(grid);
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        const char *path = write_temp(0, "bad_muscle.dat", cases[i].text, size_of(&cases[i]));
        int sentinel;
        fm_muscles *muscles = (fm_muscles *)(void *)&sentinel;
        fm_error err;
        fm_result r = fm_waters_load_muscles(grid, path, NULL, &muscles, &err);
        assert_null(muscles);
        check_error(&cases[i], path, r, &err);
    }
    fm_mesh_destroy(grid);
}

typedef struct bad_table {
    bad_file file;
    uint32_t width;
} bad_table;

static void malformed_expressions_fail_with_code_and_position(void **state)
{
    (void)state;
    static const bad_table cases[] = {
        {{"1\nA\nx 1 y\n", 0, FM_ERR_PARSE, 4, 1,
          "expected the value of y (value 2 of row 1, A) (a number), found end of file"},
         2},
        {{"1\nA\nx inf\n", 0, FM_ERR_NOT_FINITE, 3, 3, "(a finite number), found \"inf\""}, 1},
        {{"1\nA\nx 1e40\n", 0, FM_ERR_NOT_FINITE, 3, 3, "found \"1e40\""}, 1},
        {{"1\nA\nx one\n", 0, FM_ERR_PARSE, 3, 3, "found \"one\""}, 1},
        {{"2\nA\nx 1\n\nA\nx 2\n", 0, FM_ERR_DUPLICATE_NAME, 5, 1,
          "expected a row name not used before, found \"A\" (also the name of row 1)"},
         1},
        {{"1\nA\nx 1 y 2\n", 0, FM_ERR_PARSE, 3, 5, "expected end of line, found \"y\""}, 1},
        {{"2\nA\nx 1\n", 0, FM_ERR_PARSE, 4, 1, "expected the name of row 2, found end of file"},
         1},
        {{"1\nA\nx 1\nB\n", 0, FM_ERR_PARSE, 4, 1, "expected end of file after 1 rows"}, 1},
        {{"1\nA\n", 0, FM_ERR_PARSE, 3, 1, "the muscle name of value 1 of row 1 (A)"}, 1},
        {{"x\n", 0, FM_ERR_PARSE, 1, 1, "the row count (a whole number), found \"x\""}, 1},
        {{"-1\n", 0, FM_ERR_PARSE, 1, 1, "the row count (a whole number >= 0)"}, 1},
        {{"1\nA\0B\nx 1\n", 10, FM_ERR_PARSE, 2, 2, "NUL byte"}, 1},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        const bad_file *b = &cases[i].file;
        const char *path = write_temp(0, "bad_expressions.dat", b->text, size_of(b));
        int sentinel;
        fm_activation_table *table = (fm_activation_table *)(void *)&sentinel;
        fm_error err;
        fm_result r = fm_waters_load_expressions(path, cases[i].width, NULL, &table, &err);
        assert_null(table);
        check_error(b, path, r, &err);
    }
}

/* The real file read with the wrong width fails where the rows stop lining up: with 17, the
 * 18th pair of Happiness is left over on line 11 (column 31, after a tab). */
static void geoface_expressions_with_wrong_width_fail(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    const char *path = fm_test_facedata(3, "waters/expression-macros.dat");
    fm_activation_table *table = NULL;
    fm_error err;
    assert_int_equal(fm_waters_load_expressions(path, 17, NULL, &table, &err), FM_ERR_PARSE);
    assert_null(table);
    assert_int_equal(err.line, 11);
    assert_int_equal(err.column, 31);
    /* Messages quote at most 24 bytes of what they found. */
    assert_non_null(strstr(err.message, "expected end of line, found \"Right_Secondary_Frontali"));
    assert_int_equal(fm_waters_load_expressions(path, 19, NULL, &table, &err), FM_ERR_PARSE);
    assert_null(table);
    assert_int_equal(err.line, 13);
    assert_int_equal(fm_waters_load_expressions(path, 0, NULL, &table, &err), FM_ERR_INVALID_ARG);
    assert_null(table);
}

static void loaders_reject_bad_arguments_and_missing_files(void **state)
{
    (void)state;
    fm_mesh *grid = fm_test_grid(2, 1.0f);
    assert_non_null(grid);
    const char *faceline = FM_TEST_DATA_DIR "/waters_small_faceline.dat";
    const char *index = FM_TEST_DATA_DIR "/waters_small_index.dat";
    const char *missing = FM_TEST_DATA_DIR "/waters_no_such_file.dat";
    const char *muscle = write_text(0, "ok_muscle.dat", "1\nm\n0 0 1\n0 0 0\n0.1 2 45 1\n");
    const char *table_path = write_text(1, "ok_table.dat", "1\nA\nx 1\n");
    /* Non-NULL on entry: every failed load must reset its output to NULL. */
    fm_mesh *mesh = grid;
    fm_muscles *muscles = (fm_muscles *)(void *)grid;
    fm_activation_table *table = (fm_activation_table *)(void *)grid;
    fm_error err;

    assert_int_equal(fm_waters_load_face(NULL, index, NULL, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_null(mesh);
    assert_int_equal(fm_waters_load_face(faceline, NULL, NULL, &mesh, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_waters_load_face(faceline, index, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    mesh = grid;
    assert_int_equal(fm_waters_load_face(missing, index, NULL, &mesh, &err), FM_ERR_IO);
    assert_null(mesh);
    assert_non_null(strstr(err.message, missing));
    assert_int_equal(fm_waters_load_face(faceline, missing, NULL, &mesh, &err), FM_ERR_IO);

    fm_waters_desc additive = waters_desc(FM_COMBINE_ADDITIVE, NULL);
    assert_int_equal(fm_waters_load_muscles(NULL, muscle, &additive, &muscles, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(muscles);
    assert_int_equal(fm_waters_load_muscles(grid, NULL, &additive, &muscles, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_waters_load_muscles(grid, muscle, &additive, NULL, &err),
                     FM_ERR_INVALID_ARG);
    muscles = (fm_muscles *)(void *)grid;
    fm_waters_desc bad_mode = waters_desc(FM_COMBINE_NONE, NULL);
    assert_int_equal(fm_waters_load_muscles(grid, muscle, &bad_mode, &muscles, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(muscles);
    assert_non_null(strstr(err.message, "fm_waters_load_muscles: desc->mode 0"));
    bad_mode.mode = 7;
    assert_int_equal(fm_waters_load_muscles(grid, muscle, &bad_mode, &muscles, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_waters_load_muscles(grid, missing, &additive, &muscles, &err), FM_ERR_IO);
    assert_null(muscles);

    assert_int_equal(fm_waters_load_expressions(NULL, 1, NULL, &table, &err), FM_ERR_INVALID_ARG);
    assert_null(table);
    assert_int_equal(fm_waters_load_expressions(table_path, 1, NULL, NULL, &err),
                     FM_ERR_INVALID_ARG);
    table = (fm_activation_table *)(void *)grid;
    assert_int_equal(fm_waters_load_expressions(table_path, 0, NULL, &table, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(table);
    assert_int_equal(fm_waters_load_expressions(missing, 1, NULL, &table, &err), FM_ERR_IO);
    assert_null(table);

    /* And the good files load, with err cleared. */
    assert_int_equal(fm_waters_load_muscles(grid, muscle, &additive, &muscles, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    assert_int_equal(fm_waters_load_expressions(table_path, 1, NULL, &table, NULL), FM_OK);
    fm_activation_table_destroy(table);
    fm_muscles_destroy(muscles);
    fm_mesh_destroy(grid);
}

/* fm_muscles_create's errors, passed on with the muscle's line, name the loader called. */
static void muscle_file_errors_name_the_loader_and_the_muscle(void **state)
{
    (void)state;
    fm_mesh *grid = fm_test_grid(8, 0.25f);
    const char *path = write_text(0, "named_muscle.dat", "1\n  m\n0 0 1\n0 0 0\n2 1 45 1\n");
    fm_muscles *muscles = NULL;
    fm_error err;
    assert_int_equal(fm_waters_load_muscles(grid, path, NULL, &muscles, &err), FM_ERR_RANGE);
    char expected[4096 + 256]; /* the path is at most 4096 bytes */
    snprintf(expected, sizeof expected,
             "%s:2:3: fm_waters_load_muscles: muscles[0] 'm': fall_start and fall_end need "
             "0 <= fall_start < fall_end (got 2, 1)",
             path);
    assert_string_equal(err.message, expected);
    assert_null(muscles);
    fm_mesh_destroy(grid);
}

/* ---- the loaders' descriptor ----------------------------------------------------------------- */

static void waters_desc_defaults_to_sequential_and_null_means_the_defaults(void **state)
{
    (void)state;
    fm_waters_desc d;
    memset(&d, 0xab, sizeof d);
    fm_waters_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.mode, FM_COMBINE_SEQUENTIAL);
    assert_null(d.allocator);
    fm_waters_desc_default(NULL); /* a no-op */

    /* desc NULL for each loader: malloc/free, and muscles combined sequentially. */
    fm_mesh *mesh = NULL;
    fm_error err;
    assert_int_equal(fm_waters_load_face(FM_TEST_DATA_DIR "/waters_small_faceline.dat",
                                         FM_TEST_DATA_DIR "/waters_small_index.dat", NULL, &mesh,
                                         &err),
                     FM_OK);
    const char *path = write_text(0, "null_desc_muscle.dat", "1\nm\n0 0 1\n0 0 0\n0.1 2 45 1\n");
    fm_muscles *muscles = NULL;
    assert_int_equal(fm_waters_load_muscles(mesh, path, NULL, &muscles, &err), FM_OK);
    fm_muscles_info info = fm_test_muscles_info(muscles);
    assert_int_equal(info.mode, FM_COMBINE_SEQUENTIAL);
    assert_int_equal(info.muscle_count, 1);
    const char *table_path = write_text(1, "null_desc_table.dat", "1\nA\nx 1\n");
    fm_activation_table *table = NULL;
    assert_int_equal(fm_waters_load_expressions(table_path, 1, NULL, &table, &err), FM_OK);
    assert_int_equal(table_info(table).row_count, 1);
    fm_activation_table_destroy(table);
    fm_muscles_destroy(muscles);
    fm_mesh_destroy(mesh);
}

/* A descriptor from a newer header: one more field after everything this library knows. */
typedef struct newer_waters_desc {
    fm_waters_desc d;
    uint64_t newer;
} newer_waters_desc;

static void waters_desc_of_another_size_is_read_up_to_its_size(void **state)
{
    (void)state;
    const char *faceline = FM_TEST_DATA_DIR "/waters_small_faceline.dat";
    const char *index = FM_TEST_DATA_DIR "/waters_small_index.dat";
    const char *muscle = write_text(0, "sized_muscle.dat", "1\nm\n0 0 1\n0 0 0\n0.1 2 45 1\n");
    const char *table_path = write_text(1, "sized_table.dat", "1\nA\nx 1\n");
    /* A program whose fm_waters_desc ended before `allocator`: the allocator set here, which
     * would fail its first allocation, lies past struct_size and is not used; the mode is. */
    fm_test_alloc failing;
    fm_test_alloc_init(&failing, 1);
    fm_waters_desc d = waters_desc(FM_COMBINE_ADDITIVE, &failing.hooks);
    d.struct_size = (uint32_t)offsetof(fm_waters_desc, allocator);
    fm_mesh *mesh = NULL;
    fm_muscles *muscles = NULL;
    fm_activation_table *table = NULL;
    fm_error err;
    assert_int_equal(fm_waters_load_face(faceline, index, &d, &mesh, &err), FM_OK);
    assert_int_equal(fm_waters_load_muscles(mesh, muscle, &d, &muscles, &err), FM_OK);
    assert_int_equal(fm_waters_load_expressions(table_path, 1, &d, &table, &err), FM_OK);
    assert_int_equal(failing.calls, 0);
    assert_int_equal(fm_test_muscles_info(muscles).mode, FM_COMBINE_ADDITIVE);
    fm_activation_table_destroy(table);
    fm_muscles_destroy(muscles);
    fm_mesh_destroy(mesh);

    /* Larger: read when the bytes this library does not know are zero, refused otherwise. */
    newer_waters_desc newer;
    memset(&newer, 0, sizeof newer);
    newer.d = waters_desc(FM_COMBINE_ADDITIVE, NULL);
    newer.d.struct_size = (uint32_t)sizeof newer;
    assert_int_equal(fm_waters_load_face(faceline, index, &newer.d, &mesh, &err), FM_OK);
    newer.newer = 1;
    muscles = (fm_muscles *)(void *)mesh;
    assert_int_equal(fm_waters_load_muscles(mesh, muscle, &newer.d, &muscles, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(muscles);
    assert_non_null(strstr(err.message, "fm_waters_load_muscles: desc sets byte"));
    fm_mesh *other = mesh;
    assert_int_equal(fm_waters_load_face(faceline, index, &newer.d, &other, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(other);
    assert_non_null(strstr(err.message, "fm_waters_load_face: desc sets byte"));
    table = (fm_activation_table *)(void *)mesh;
    assert_int_equal(fm_waters_load_expressions(table_path, 1, &newer.d, &table, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(table);
    assert_non_null(strstr(err.message, "fm_waters_load_expressions: desc sets byte"));
    /* A size under 4 cannot even hold struct_size. */
    d.struct_size = 0;
    assert_int_equal(fm_waters_load_muscles(mesh, muscle, &d, &muscles, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "desc->struct_size is 0"));
    fm_mesh_destroy(mesh);
}

static void activation_table_info_writes_nothing_past_a_small_struct_size(void **state)
{
    (void)state;
    const char *path = write_text(0, "info_rows.dat", "2\nSmile\nx 1 y 2\nFrown\nx -1 y 0\n");
    fm_activation_table *table = NULL;
    assert_int_equal(fm_waters_load_expressions(path, 2, NULL, &table, NULL), FM_OK);
    fm_activation_table_info info = table_info(table);
    assert_int_equal(info.struct_size, sizeof info);
    assert_int_equal(info.row_count, 2);
    assert_int_equal(info.width, 2);
    /* An info struct that ended after row_count. */
    memset(&info, 0xab, sizeof info);
    info.struct_size = (uint32_t)offsetof(fm_activation_table_info, width);
    assert_int_equal(fm_activation_table_get_info(table, &info), FM_OK);
    assert_int_equal(info.struct_size, offsetof(fm_activation_table_info, width));
    assert_int_equal(info.row_count, 2);
    assert_int_equal(info.width, 0xababababu);
    info.struct_size = 2;
    assert_int_equal(fm_activation_table_get_info(table, &info), FM_ERR_INVALID_ARG);
    fm_activation_table_destroy(table);
}

/* ---- allocation failure and hostile bytes ------------------------------------------------- */

/* Fails the 1st, 2nd, ... allocation of one load until the load succeeds; every failed run
 * must report out-of-memory, give no object and leave no block allocated. */
typedef fm_result (*load_fn)(const fm_allocator *a, void **out, void *ctx);
typedef void (*destroy_fn)(void *object);

static void inject_failures(load_fn load, destroy_fn destroy, void *ctx, const char *what)
{
    long failures = 0;
    for (long n = 1;; n++) {
        assert_in_range(n, 1, 9999);
        fm_test_alloc t;
        fm_test_alloc_init(&t, n);
        void *object = (void *)&t;
        fm_result r = load(&t.hooks, &object, ctx);
        if (r == FM_OK) {
            assert_non_null(object);
            destroy(object);
            assert_int_equal(t.live_blocks, 0);
            break;
        }
        assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
        assert_null(object);
        assert_int_equal(t.live_blocks, 0);
        assert_int_equal(t.live_bytes, 0);
        failures++;
    }
    print_message("%s: %ld allocations, each failure handled\n", what, failures);
    assert_in_range(failures, 3, 9999);
}

typedef struct load_ctx {
    fm_mesh *mesh;
} load_ctx;

static fm_result load_face_with(const fm_allocator *a, void **out, void *ctx)
{
    (void)ctx;
    fm_mesh *mesh = (fm_mesh *)*out;
    fm_waters_desc d = waters_desc(FM_COMBINE_SEQUENTIAL, a);
    fm_result r = fm_waters_load_face(fm_test_facedata(0, "waters/faceline.dat"),
                                      fm_test_facedata(1, "waters/index.dat"), &d, &mesh, NULL);
    *out = mesh;
    return r;
}

static fm_result load_muscles_with(const fm_allocator *a, void **out, void *ctx)
{
    fm_muscles *muscles = (fm_muscles *)*out;
    fm_waters_desc d = waters_desc(FM_COMBINE_SEQUENTIAL, a);
    fm_result r = fm_waters_load_muscles(
        ((load_ctx *)ctx)->mesh, fm_test_facedata(2, "waters/muscle.dat"), &d, &muscles, NULL);
    *out = muscles;
    return r;
}

static fm_result load_expressions_with(const fm_allocator *a, void **out, void *ctx)
{
    (void)ctx;
    fm_activation_table *table = (fm_activation_table *)*out;
    fm_error err;
    fm_waters_desc d = waters_desc(FM_COMBINE_SEQUENTIAL, a);
    fm_result r = fm_waters_load_expressions(fm_test_facedata(3, "waters/expression-macros.dat"),
                                             GEOFACE_MUSCLES, &d, &table, &err);
    *out = table;
    return r;
}

static void destroy_mesh(void *p) { fm_mesh_destroy(p); }
static void destroy_muscles(void *p) { fm_muscles_destroy(p); }
static void destroy_table(void *p) { fm_activation_table_destroy(p); }

static void loaders_fail_cleanly_at_every_allocation(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    inject_failures(load_face_with, destroy_mesh, NULL, "fm_waters_load_face");
    load_ctx ctx = {load_geoface_face()};
    inject_failures(load_muscles_with, destroy_muscles, &ctx, "fm_waters_load_muscles");
    inject_failures(load_expressions_with, destroy_table, NULL, "fm_waters_load_expressions");
    fm_mesh_destroy(ctx.mesh);
}

/* Deterministic pseudo-random numbers (a 64-bit LCG), so a failure can be replayed. */
static uint32_t next_random(uint64_t *s)
{
    *s = *s * 6364136223846793005ull + 1442695040888963407ull;
    return (uint32_t)(*s >> 33);
}

/* A copy of `text` with a few bytes replaced, inserted or removed, or cut short. */
static size_t mutate(const char *text, size_t size, char *out, size_t cap, uint64_t *seed)
{
    static const char alphabet[] = "0123456789-+.eE \t\n\r\0x/1000";
    memcpy(out, text, size);
    size_t n = size;
    int edits = 1 + (int)(next_random(seed) % 4);
    for (int e = 0; e < edits && n > 0; e++) {
        size_t at = next_random(seed) % n;
        char c = (next_random(seed) & 1) ? alphabet[next_random(seed) % (sizeof alphabet - 1)]
                                         : (char)(next_random(seed) & 0xff);
        switch (next_random(seed) % 4) {
        case 0: out[at] = c; break;
        case 1:
            if (n < cap) {
                memmove(out + at + 1, out + at, n - at);
                out[at] = c;
                n++;
            }
            break;
        case 2:
            memmove(out + at, out + at + 1, n - at - 1);
            n--;
            break;
        default: n = at; break;
        }
    }
    return n;
}

/* The most bytes read from a geoface file, and the room a mutation may add to them. */
#define SLURP_MAX (1u << 16)
#define MUTATION_ROOM 64u

static char *slurp(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    char *buf = malloc(SLURP_MAX);
    assert_non_null(buf);
    *size = fread(buf, 1, SLURP_MAX, f);
    fclose(f);
    return buf;
}

/* Whatever the bytes, a load either succeeds or fails with a message, never leaks, and on
 * failure gives no object. */
static void loaders_survive_mutated_geoface_files(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    const char *names[4] = {"waters/faceline.dat", "waters/index.dat", "waters/muscle.dat",
                            "waters/expression-macros.dat"};
    char *orig[COUNT_OF(names)];
    size_t size[COUNT_OF(names)];
    for (int f = 0; f < 4; f++)
        orig[f] = slurp(fm_test_facedata(f, names[f]), &size[f]);
    fm_mesh *face = load_geoface_face();
    size_t cap = SLURP_MAX + MUTATION_ROOM;
    char *buf = malloc(cap);
    assert_non_null(buf);
    uint64_t seed = 12345;
    long ok = 0, failed = 0;
    for (int round = 0; round < 150; round++)
        for (int f = 0; f < 4; f++) {
            size_t n = mutate(orig[f], size[f], buf, cap, &seed);
            const char *path = write_temp(0, "mutated.dat", buf, n);
            fm_test_alloc t;
            fm_test_alloc_init(&t, 0);
            fm_error err;
            void *object = NULL;
            fm_result r;
            fm_waters_desc d = waters_desc(FM_COMBINE_ADDITIVE, &t.hooks);
            if (f < 2) {
                fm_mesh *mesh = NULL;
                r = fm_waters_load_face(f == 0 ? path : fm_test_facedata(0, names[0]),
                                        f == 1 ? path : fm_test_facedata(1, names[1]), &d, &mesh,
                                        &err);
                object = mesh;
                fm_mesh_destroy(mesh);
            } else if (f == 2) {
                fm_muscles *muscles = NULL;
                r = fm_waters_load_muscles(face, path, &d, &muscles, &err);
                object = muscles;
                fm_muscles_destroy(muscles);
            } else {
                fm_activation_table *table = NULL;
                r = fm_waters_load_expressions(path, GEOFACE_MUSCLES, &d, &table, &err);
                object = table;
                fm_activation_table_destroy(table);
            }
            assert_int_equal(err.code, r);
            if (r == FM_OK) {
                ok++;
            } else {
                failed++;
                assert_null(object);
                assert_int_not_equal(err.message[0], '\0');
            }
            assert_int_equal(t.live_blocks, 0);
        }
    print_message("mutated inputs: %ld loaded, %ld rejected\n", ok, failed);
    assert_int_not_equal(failed, 0);
    free(buf);
    for (int f = 0; f < 4; f++)
        free(orig[f]);
    fm_mesh_destroy(face);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(geoface_face_equals_golden_rest_obj),
        cmocka_unit_test(geoface_face_alternates_triangles_and_their_mirror_images),
        cmocka_unit_test(small_face_welds_mirrored_centreline_and_numbers_by_first_use),
        cmocka_unit_test(face_weld_keeps_points_that_differ_only_in_z),
        cmocka_unit_test(geoface_muscles_take_head_tail_and_falloff_from_muscle_dat),
        cmocka_unit_test(muscle_names_are_trimmed_lines_and_crlf_is_accepted),
        cmocka_unit_test(geoface_single_muscles_match_golden_in_both_modes),
        cmocka_unit_test(geoface_expressions_match_golden_in_sequential_mode),
        cmocka_unit_test(geoface_face_stays_symmetric_under_symmetric_activations),
        cmocka_unit_test(geoface_expression_table_has_six_rows_of_eighteen),
        cmocka_unit_test(activation_table_queries_reject_bad_arguments),
        cmocka_unit_test(expression_pairs_are_free_form_and_matched_by_order),
        cmocka_unit_test(malformed_faceline_fails_with_code_and_position),
        cmocka_unit_test(malformed_index_fails_with_code_and_position),
        cmocka_unit_test(malformed_muscles_fail_with_code_and_position),
        cmocka_unit_test(malformed_expressions_fail_with_code_and_position),
        cmocka_unit_test(geoface_expressions_with_wrong_width_fail),
        cmocka_unit_test(loaders_reject_bad_arguments_and_missing_files),
        cmocka_unit_test(muscle_file_errors_name_the_loader_and_the_muscle),
        cmocka_unit_test(waters_desc_defaults_to_sequential_and_null_means_the_defaults),
        cmocka_unit_test(waters_desc_of_another_size_is_read_up_to_its_size),
        cmocka_unit_test(activation_table_info_writes_nothing_past_a_small_struct_size),
        cmocka_unit_test(loaders_fail_cleanly_at_every_allocation),
        cmocka_unit_test(loaders_survive_mutated_geoface_files),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
