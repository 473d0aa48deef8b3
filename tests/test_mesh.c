/* fm_mesh: creation from caller arrays, every query, normals, groups, landmarks, rejections and
 * failure injection. */
#include "fm_test.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "mesh.h"

/* A non-NULL value to preload *out_mesh with, so that a failed create visibly clears it. */
static fm_mesh sentinel_mesh;

static fm_mesh *create_ok(const fm_mesh_desc *desc)
{
    fm_error err;
    memset(&err, 0x5a, sizeof err);
    fm_mesh *mesh = &sentinel_mesh;
    assert_int_equal(fm_mesh_create(desc, &mesh, &err), FM_OK);
    assert_non_null(mesh);
    assert_ptr_not_equal(mesh, &sentinel_mesh);
    /* Success clears the error record. */
    assert_int_equal(err.code, FM_OK);
    assert_int_equal(err.line, 0);
    assert_int_equal(err.column, 0);
    assert_string_equal(err.message, "");
    return mesh;
}

/* Asserts that creating from desc fails with `code`, clears *out_mesh, leaks nothing through the
 * desc's allocator (replaced by a counting one), and says why in a message that contains the
 * culprit strings (the second may be NULL). The same call with err NULL fails the same way. */
static void expect_rejected(const fm_mesh_desc *desc, fm_result code, const char *culprit,
                            const char *culprit2)
{
    fm_mesh_desc d = *desc;
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    d.allocator = &ta.hooks;

    fm_error err;
    memset(&err, 0, sizeof err);
    fm_mesh *mesh = &sentinel_mesh;
    fm_result r = fm_mesh_create(&d, &mesh, &err);
    if (r != code)
        print_message("expected %d, got %d: %s\n", (int)code, (int)r, err.message);
    assert_int_equal(r, code);
    assert_null(mesh);
    assert_int_equal(err.code, code);
    assert_true(err.message[0] != '\0');
    assert_non_null(memchr(err.message, '\0', sizeof err.message));
    if (!strstr(err.message, culprit) || (culprit2 && !strstr(err.message, culprit2)))
        print_message("message \"%s\" should mention \"%s\"%s%s\n", err.message, culprit,
                      culprit2 ? " and " : "", culprit2 ? culprit2 : "");
    assert_non_null(strstr(err.message, culprit));
    if (culprit2)
        assert_non_null(strstr(err.message, culprit2));
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);

    mesh = &sentinel_mesh;
    assert_int_equal(fm_mesh_create(&d, &mesh, NULL), code);
    assert_null(mesh);
    assert_int_equal(ta.live_blocks, 0);
}

static void assert_vec3(const float *v, double x, double y, double z, double tolerance)
{
    assert_float_equal(v[0], x, tolerance);
    assert_float_equal(v[1], y, tolerance);
    assert_float_equal(v[2], z, tolerance);
}

static void assert_vec3_exact(const float *v, float x, float y, float z)
{
    assert_float_exact(v[0], x);
    assert_float_exact(v[1], y);
    assert_float_exact(v[2], z);
}

/* The corners of polygon p: its first index and how many. */
static void assert_polygon(const fm_mesh_info *info, uint32_t p, uint32_t first, uint32_t size)
{
    assert_in_range(p, 0, info->polygon_count - 1);
    assert_int_equal(info->polygon_first[p], first);
    assert_int_equal(info->polygon_first[p + 1] - info->polygon_first[p], size);
}

static fm_landmark_desc landmark_at(const fm_mesh *mesh, uint32_t l)
{
    fm_landmark_desc lm = {NULL, 0};
    assert_int_equal(fm_mesh_get_landmark(mesh, l, &lm), FM_OK);
    return lm;
}

/* The byte pattern that marks bytes a call must not write. */
#define UNTOUCHED 0xa5

static unsigned char *patterned(size_t size)
{
    unsigned char *b = malloc(size);
    assert_non_null(b);
    memset(b, UNTOUCHED, size);
    return b;
}

static void assert_untouched(const unsigned char *b, size_t from, size_t to)
{
    for (size_t k = from; k < to; k++)
        if (b[k] != UNTOUCHED) {
            print_message("byte %zu was written\n", k);
            fail();
        }
}

/* ---------------------------------------------------------------------------------------------
 * A mesh with every feature: a unit square quad and a triangle to an apex, UVs, two groups and
 * two landmarks. The rejection tests break one thing in it at a time. */

typedef struct fixture {
    float positions[5 * 3];
    uint32_t sizes[2];
    uint32_t indices[7];
    float uvs[14];
    uint32_t jaw_vertices[3];
    float jaw_weights[3];
    uint32_t lips_vertices[2];
    fm_vertex_group_desc groups[2];
    fm_landmark_desc landmarks[2];
    fm_mesh_desc desc;
} fixture;

static void fixture_init(fixture *f)
{
    static const float positions[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 0.5f, 0.5f, 1};
    static const uint32_t sizes[2] = {4, 3};
    static const uint32_t indices[7] = {0, 1, 2, 3, 0, 1, 4};
    static const float uvs[14] = {0, 0, 1, 0, 1, 1, 0, 1, 0.25f, 0, 0.75f, 0, 0.5f, 1};
    static const uint32_t jaw_vertices[3] = {2, 0, 1};
    static const float jaw_weights[3] = {0.5f, 1.0f, 0.25f};
    static const uint32_t lips_vertices[2] = {4, 3};
    memcpy(f->positions, positions, sizeof positions);
    memcpy(f->sizes, sizes, sizeof sizes);
    memcpy(f->indices, indices, sizeof indices);
    memcpy(f->uvs, uvs, sizeof uvs);
    memcpy(f->jaw_vertices, jaw_vertices, sizeof jaw_vertices);
    memcpy(f->jaw_weights, jaw_weights, sizeof jaw_weights);
    memcpy(f->lips_vertices, lips_vertices, sizeof lips_vertices);
    f->groups[0].name = "jaw";
    f->groups[0].vertices = f->jaw_vertices;
    f->groups[0].weights = f->jaw_weights;
    f->groups[0].count = 3;
    f->groups[1].name = "lips";
    f->groups[1].vertices = f->lips_vertices;
    f->groups[1].weights = NULL;
    f->groups[1].count = 2;
    f->landmarks[0].name = "chin";
    f->landmarks[0].vertex = 0;
    f->landmarks[1].name = "nose_tip";
    f->landmarks[1].vertex = 4;
    fm_mesh_desc_default(&f->desc);
    f->desc.vertex_count = 5;
    f->desc.positions = f->positions;
    f->desc.polygon_count = 2;
    f->desc.polygon_sizes = f->sizes;
    f->desc.indices = f->indices;
    f->desc.index_count = 7;
    f->desc.corner_uvs = f->uvs;
    f->desc.groups = f->groups;
    f->desc.group_count = 2;
    f->desc.landmarks = f->landmarks;
    f->desc.landmark_count = 2;
}

/* ---------------------------------------------------------------------------------------------
 * Creation and read-back */

static void mesh_desc_default_is_empty_with_stride_12(void **state)
{
    (void)state;
    fm_mesh_desc d;
    memset(&d, 0x5a, sizeof d);
    fm_mesh_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof(fm_mesh_desc));
    assert_int_equal(d.position_stride, 12);
    assert_int_equal(d.vertex_count, 0);
    assert_null(d.positions);
    assert_int_equal(d.polygon_count, 0);
    assert_null(d.polygon_sizes);
    assert_null(d.indices);
    assert_int_equal(d.index_count, 0);
    assert_null(d.corner_uvs);
    assert_null(d.groups);
    assert_int_equal(d.group_count, 0);
    assert_null(d.landmarks);
    assert_int_equal(d.landmark_count, 0);
    assert_null(d.allocator);
    fm_mesh_desc_default(NULL); /* must not crash */
}

static void mesh_triangle_has_its_counts_and_one_polygon(void **state)
{
    (void)state;
    const float positions[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t indices[3] = {0, 1, 2};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 3;
    d.positions = positions;
    d.polygon_count = 1;
    d.indices = indices;
    d.index_count = 3;
    fm_mesh *mesh = create_ok(&d);

    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.struct_size, sizeof info);
    assert_int_equal(info.vertex_count, 3);
    assert_int_equal(info.polygon_count, 1);
    assert_int_equal(info.index_count, 3);
    assert_int_equal(info.group_count, 0);
    assert_int_equal(info.landmark_count, 0);
    assert_null(info.corner_uvs);
    assert_polygon(&info, 0, 0, 3);
    /* One polygon: polygon_first holds its start and the end of the index array. */
    assert_int_equal(info.polygon_first[1], info.index_count);
    assert_memory_equal(info.indices, indices, sizeof indices);
    fm_mesh_destroy(mesh);
}

static void mesh_quad_is_one_polygon_of_four_corners(void **state)
{
    (void)state;
    const float positions[12] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0};
    const uint32_t sizes[1] = {4};
    const uint32_t indices[4] = {0, 1, 2, 3};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 4;
    d.positions = positions;
    d.polygon_count = 1;
    d.polygon_sizes = sizes;
    d.indices = indices;
    d.index_count = 4;
    fm_mesh *mesh = create_ok(&d);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.vertex_count, 4);
    assert_int_equal(info.polygon_count, 1);
    assert_int_equal(info.index_count, 4);
    assert_polygon(&info, 0, 0, 4);
    assert_memory_equal(info.indices, indices, sizeof indices);
    fm_mesh_destroy(mesh);
}

static void mesh_ngons_keep_their_first_and_size(void **state)
{
    (void)state;
    /* A regular-ish hexagon around vertex 0, then a triangle and a pentagon reusing its ring:
     * polygons start at 0, 6 and 9 and have 6, 3 and 5 corners. */
    const float positions[8 * 3] = {0,  0, 0, 2,  0,  0, 1, 2,  0, -1, 2, 0,
                                    -2, 0, 0, -1, -2, 0, 1, -2, 0, 0,  0, 1};
    const uint32_t sizes[3] = {6, 3, 5};
    const uint32_t indices[14] = {1, 2, 3, 4, 5, 6, 0, 1, 7, 7, 2, 3, 4, 0};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 8;
    d.positions = positions;
    d.polygon_count = 3;
    d.polygon_sizes = sizes;
    d.indices = indices;
    d.index_count = 14;
    fm_mesh *mesh = create_ok(&d);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.polygon_count, 3);
    assert_int_equal(info.index_count, 14);
    const uint32_t want_first[3] = {0, 6, 9}, want_size[3] = {6, 3, 5};
    for (uint32_t p = 0; p < 3; p++)
        assert_polygon(&info, p, want_first[p], want_size[p]);
    /* The offsets end with the index count: there is no fourth polygon. */
    assert_int_equal(info.polygon_first[3], 14);
    assert_memory_equal(info.indices, indices, sizeof indices);
    fm_mesh_destroy(mesh);
}

static void mesh_copies_caller_arrays(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    /* Keep copies of what was passed, then scribble over every caller array. */
    fixture before;
    fixture_init(&before);
    fm_mesh *mesh = create_ok(&f.desc);
    memset(f.positions, 0x7f, sizeof f.positions);
    memset(f.indices, 0, sizeof f.indices);
    memset(f.sizes, 0, sizeof f.sizes);
    memset(f.uvs, 0, sizeof f.uvs);
    memset(f.jaw_vertices, 0, sizeof f.jaw_vertices);
    memset(f.jaw_weights, 0, sizeof f.jaw_weights);
    f.groups[0].name = "changed";
    f.landmarks[0].name = "changed";
    f.landmarks[1].vertex = 1;

    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_ptr_not_equal(info.indices, f.indices);
    assert_memory_equal(info.indices, before.indices, sizeof before.indices);
    assert_non_null(info.corner_uvs);
    assert_ptr_not_equal(info.corner_uvs, f.uvs);
    assert_memory_equal(info.corner_uvs, before.uvs, sizeof before.uvs);
    float got[15];
    assert_int_equal(fm_mesh_get_positions(mesh, got, 12), FM_OK);
    assert_memory_equal(got, before.positions, sizeof got);
    assert_polygon(&info, 1, 4, 3);
    fm_vertex_group_desc jaw = fm_test_group_at(mesh, 0);
    assert_string_equal(jaw.name, "jaw");
    assert_int_equal(jaw.vertices[0], 0);
    assert_int_equal(jaw.vertices[2], 2);
    assert_string_equal(landmark_at(mesh, 0).name, "chin");
    assert_int_equal(landmark_at(mesh, 1).vertex, 4);
    fm_mesh_destroy(mesh);
}

/* Values chosen so that any conversion or reordering would show: a denormal, -0, the extremes. */
static const float awkward[4 * 3] = {0.1f,   -0.0f, 1e-40f,      FLT_MAX,     -FLT_MIN, 3.14159274f,
                                     -1e30f, 7.5f,  16777215.0f, 1.0f / 3.0f, -2.0f,    0.0f};
static const uint32_t awkward_indices[6] = {0, 1, 2, 0, 2, 3};

static fm_mesh *awkward_mesh(const float *positions, uint32_t stride)
{
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 4;
    d.positions = positions;
    d.position_stride = stride;
    d.polygon_count = 2;
    d.indices = awkward_indices;
    d.index_count = 6;
    return create_ok(&d);
}

/* Reads the mesh's positions at `stride` into a patterned buffer and checks every xyz triple
 * bit for bit, and that no byte between or after the triples was written. */
static void check_positions_at_stride(const fm_mesh *mesh, const float *want, uint32_t n,
                                      uint32_t stride)
{
    size_t size = (size_t)n * stride + 64;
    unsigned char *buf = patterned(size);
    assert_int_equal(fm_mesh_get_positions(mesh, (float *)(void *)buf, stride), FM_OK);
    for (uint32_t i = 0; i < n; i++) {
        for (int c = 0; c < 3; c++) {
            float got;
            memcpy(&got, buf + (size_t)i * stride + 4 * (size_t)c, sizeof got);
            assert_int_equal(fm_test_bits(got), fm_test_bits(want[3 * i + (uint32_t)c]));
        }
        assert_untouched(buf, (size_t)i * stride + 12, (size_t)(i + 1) * stride);
    }
    assert_untouched(buf, (size_t)n * stride, size);
    free(buf);
}

static void mesh_positions_read_back_bit_exact_at_strides_12_16_32(void **state)
{
    (void)state;
    fm_mesh *mesh = awkward_mesh(awkward, 12);
    check_positions_at_stride(mesh, awkward, 4, 12);
    check_positions_at_stride(mesh, awkward, 4, 16);
    check_positions_at_stride(mesh, awkward, 4, 32);
    fm_mesh_destroy(mesh);
}

static void mesh_reads_input_positions_at_stride_16(void **state)
{
    (void)state;
    /* The fourth float of each vertex is a NaN that is not a coordinate and must be skipped. */
    float interleaved[4 * 4];
    for (int i = 0; i < 4; i++) {
        memcpy(interleaved + 4 * i, awkward + 3 * i, 3 * sizeof(float));
        interleaved[4 * i + 3] = NAN;
    }
    fm_mesh *mesh = awkward_mesh(interleaved, 16);
    check_positions_at_stride(mesh, awkward, 4, 12);
    fm_mesh_destroy(mesh);
}

static void mesh_get_positions_rejects_bad_stride_and_null(void **state)
{
    (void)state;
    fm_mesh *mesh = awkward_mesh(awkward, 12);
    const uint32_t bad[4] = {0, 8, 14, 13};
    for (int k = 0; k < 4; k++) {
        unsigned char *buf = patterned(4 * 32);
        assert_int_equal(fm_mesh_get_positions(mesh, (float *)(void *)buf, bad[k]),
                         FM_ERR_BAD_STRIDE);
        assert_untouched(buf, 0, 4 * 32);
        free(buf);
    }
    assert_int_equal(fm_mesh_get_positions(mesh, NULL, 12), FM_ERR_INVALID_ARG);
    fm_mesh_destroy(mesh);
}

static void mesh_bounds_are_the_box_of_every_vertex(void **state)
{
    (void)state;
    /* Vertex 3 is used by no polygon; it still belongs to the rest positions. */
    const float positions[12] = {-1, 2, 3, 4, -5, 6, 0, 0, -7, 10, 0.5f, 0};
    const uint32_t indices[3] = {0, 1, 2};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 4;
    d.positions = positions;
    d.polygon_count = 1;
    d.indices = indices;
    d.index_count = 3;
    fm_mesh *mesh = create_ok(&d);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    /* Exact: the bounds are copies of input coordinates. */
    assert_vec3_exact(info.bounds_min, -1.0f, -5.0f, -7.0f);
    assert_vec3_exact(info.bounds_max, 10.0f, 2.0f, 6.0f);
    assert_int_equal(fm_mesh_get_info(mesh, NULL), FM_ERR_INVALID_ARG);
    fm_mesh_destroy(mesh);

    /* Extreme values: x spans -1e30 .. FLT_MAX, y -2 .. 7.5, z 0 .. 16777215 (the -0 in y and
     * the denormal in z lie inside). */
    fm_mesh *m2 = awkward_mesh(awkward, 12);
    info = fm_test_mesh_info(m2);
    assert_vec3_exact(info.bounds_min, -1e30f, -2.0f, 0.0f);
    assert_vec3_exact(info.bounds_max, FLT_MAX, 7.5f, 16777215.0f);
    fm_mesh_destroy(m2);
}

static void mesh_bounds_of_points_off_the_origin_do_not_reach_it(void **state)
{
    (void)state;
    /* Every coordinate negative, then every one positive: no side of the box may stretch to
     * 0. Exact, as above. */
    const float below[6] = {-1, -2, -3, -4, -5, -6}, above[6] = {1, 2, 3, 4, 5, 6};
    fm_mesh *mesh = fm_test_points(below, 2);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_vec3_exact(info.bounds_min, -4.0f, -5.0f, -6.0f);
    assert_vec3_exact(info.bounds_max, -1.0f, -2.0f, -3.0f);
    fm_mesh_destroy(mesh);
    mesh = fm_test_points(above, 2);
    info = fm_test_mesh_info(mesh);
    assert_vec3_exact(info.bounds_min, 1.0f, 2.0f, 3.0f);
    assert_vec3_exact(info.bounds_max, 4.0f, 5.0f, 6.0f);
    fm_mesh_destroy(mesh);
}

/* ---------------------------------------------------------------------------------------------
 * Normals. Where every Newell term is a small integer the result is exact in float and is
 * compared exactly; elsewhere the tolerance is 1e-6, a few ulps of a unit component. */

static fm_mesh *square_mesh(int as_triangles, int reversed, int extra_vertex)
{
    static const float positions[5 * 3] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 5, 5, 5};
    static const uint32_t quad[4] = {0, 1, 2, 3}, quad_rev[4] = {0, 3, 2, 1};
    static const uint32_t tris[6] = {0, 1, 2, 0, 2, 3}, tris_rev[6] = {0, 2, 1, 0, 3, 2};
    static const uint32_t quad_size[1] = {4};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = extra_vertex ? 5 : 4;
    d.positions = positions;
    if (as_triangles) {
        d.polygon_count = 2;
        d.indices = reversed ? tris_rev : tris;
        d.index_count = 6;
    } else {
        d.polygon_count = 1;
        d.polygon_sizes = quad_size;
        d.indices = reversed ? quad_rev : quad;
        d.index_count = 4;
    }
    return create_ok(&d);
}

static void mesh_normals_of_unit_square_point_up_z(void **state)
{
    (void)state;
    for (int tri = 0; tri < 2; tri++) {
        fm_mesh *mesh = square_mesh(tri, 0, 0);
        float n[4 * 3];
        memset(n, 0x7f, sizeof n);
        assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
        for (int i = 0; i < 4; i++)
            assert_vec3_exact(n + 3 * i, 0.0f, 0.0f, 1.0f);
        fm_mesh_destroy(mesh);
    }
}

static void mesh_normals_flip_with_reversed_winding(void **state)
{
    (void)state;
    for (int tri = 0; tri < 2; tri++) {
        fm_mesh *mesh = square_mesh(tri, 1, 0);
        float n[4 * 3];
        assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
        for (int i = 0; i < 4; i++)
            assert_vec3_exact(n + 3 * i, 0.0f, 0.0f, -1.0f);
        fm_mesh_destroy(mesh);
    }
}

/* Triangle A = (v0, v1, v2) lies in z = 0 with legs of 2: area 2, Newell vector (0, 0, 4).
 * Triangle B = (v0, v3, v4) lies in x = 0 with legs of 1: area 1/2, Newell vector (1, 0, 0).
 * They share v0 only, whose normal is therefore (1, 0, 4) / sqrt(17), not the unweighted
 * (1, 0, 1) / sqrt(2). */
static const float two_planes[5 * 3] = {0, 0, 0, 2, 0, 0, 0, 2, 0, 0, 1, 0, 0, 0, 1};
static const uint32_t two_planes_ccw[6] = {0, 1, 2, 0, 3, 4};
static const uint32_t two_planes_cw[6] = {0, 2, 1, 0, 4, 3};

static fm_mesh *two_planes_mesh(const uint32_t *indices)
{
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 5;
    d.positions = two_planes;
    d.polygon_count = 2;
    d.indices = indices;
    d.index_count = 6;
    return create_ok(&d);
}

static void mesh_normals_are_area_weighted_at_a_shared_vertex(void **state)
{
    (void)state;
    const double tol = 1e-6;
    const double s = 1.0 / sqrt(17.0);
    for (int flip = 0; flip < 2; flip++) {
        fm_mesh *mesh = two_planes_mesh(flip ? two_planes_cw : two_planes_ccw);
        double sign = flip ? -1.0 : 1.0;
        float n[5 * 3];
        assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
        assert_vec3(n + 0, sign * s, 0.0, sign * 4.0 * s, tol);
        assert_vec3(n + 3, 0.0, 0.0, sign, tol);
        assert_vec3(n + 6, 0.0, 0.0, sign, tol);
        assert_vec3(n + 9, sign, 0.0, 0.0, tol);
        assert_vec3(n + 12, sign, 0.0, 0.0, tol);
        /* Unit length, within the same tolerance. */
        assert_float_equal(sqrt((double)n[0] * n[0] + (double)n[1] * n[1] + (double)n[2] * n[2]),
                           1.0, tol);
        fm_mesh_destroy(mesh);
    }
}

static void mesh_normals_follow_posed_positions(void **state)
{
    (void)state;
    fm_mesh *mesh = square_mesh(0, 0, 0);
    /* The square turned 90 degrees about +y: (x, y, 0) -> (0, y, -x), so +z turns to +x.
     * Given at stride 16 with a NaN in the unused fourth float. */
    const float posed[4 * 4] = {0, 0, 0, NAN, 0, 0, -1, NAN, 0, 1, -1, NAN, 0, 1, 0, NAN};
    float n[4 * 3];
    assert_int_equal(fm_mesh_compute_normals(mesh, posed, 16, n, 12), FM_OK);
    for (int i = 0; i < 4; i++)
        assert_vec3_exact(n + 3 * i, 1.0f, 0.0f, 0.0f);

    /* The rest pose is unchanged by that call, and passing it explicitly equals passing NULL. */
    float rest[4 * 3], n_null[4 * 3], n_rest[4 * 3];
    assert_int_equal(fm_mesh_get_positions(mesh, rest, 12), FM_OK);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n_null, 12), FM_OK);
    assert_int_equal(fm_mesh_compute_normals(mesh, rest, 12, n_rest, 12), FM_OK);
    assert_memory_equal(n_null, n_rest, sizeof n_null);
    assert_float_exact(n_null[2], 1.0f);
    fm_mesh_destroy(mesh);
}

static void mesh_normal_of_unused_or_zero_area_vertex_is_zero(void **state)
{
    (void)state;
    fm_mesh *mesh = square_mesh(1, 0, 1);
    float n[5 * 3];
    memset(n, 0x7f, sizeof n);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
    assert_vec3_exact(n + 12, 0.0f, 0.0f, 0.0f);
    assert_float_exact(n[2], 1.0f);
    fm_mesh_destroy(mesh);

    /* Three distinct but collinear vertices: a valid polygon of zero area. */
    const float line[9] = {0, 0, 0, 1, 0, 0, 2, 0, 0};
    const uint32_t idx[3] = {0, 1, 2};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 3;
    d.positions = line;
    d.polygon_count = 1;
    d.indices = idx;
    d.index_count = 3;
    mesh = create_ok(&d);
    memset(n, 0x7f, sizeof n);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
    for (int k = 0; k < 9; k++)
        assert_float_exact(n[k], 0.0f);
    fm_mesh_destroy(mesh);
}

static void mesh_normals_stay_finite_when_the_newell_sum_overflows(void **state)
{
    (void)state;
    /* Legs of 1e20: the Newell term (x1 - x2)(y1 + y2) = 1e40 overflows a float. The library
     * promises finite normals, and a zero normal is allowed, so only finiteness is asserted;
     * the buffer starts as NaNs so that an unwritten component fails too. */
    const float big[9] = {0, 0, 0, 1e20f, 0, 0, 0, 1e20f, 0};
    const uint32_t idx[3] = {0, 1, 2};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 3;
    d.positions = big;
    d.polygon_count = 1;
    d.indices = idx;
    d.index_count = 3;
    fm_mesh *mesh = create_ok(&d);
    float n[9];
    memset(n, 0xff, sizeof n);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, n, 12), FM_OK);
    for (int k = 0; k < 9; k++)
        assert_true(isfinite(n[k]));
    fm_mesh_destroy(mesh);
}

static void mesh_normals_at_stride_32_leave_other_bytes_alone(void **state)
{
    (void)state;
    fm_mesh *mesh = two_planes_mesh(two_planes_ccw);
    float want[5 * 3];
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, want, 12), FM_OK);
    size_t size = 5 * 32 + 64;
    unsigned char *buf = patterned(size);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, (float *)(void *)buf, 32), FM_OK);
    for (int i = 0; i < 5; i++) {
        assert_memory_equal(buf + 32 * i, want + 3 * i, 12);
        assert_untouched(buf, (size_t)(32 * i + 12), (size_t)(32 * (i + 1)));
    }
    assert_untouched(buf, 5 * 32, size);
    free(buf);
    fm_mesh_destroy(mesh);
}

static void mesh_normals_can_share_an_interleaved_buffer_with_positions(void **state)
{
    (void)state;
    fm_mesh *mesh = two_planes_mesh(two_planes_ccw);
    float want[5 * 3];
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, want, 12), FM_OK);
    /* Vertex layout: position at bytes 0..11, normal at 16..27, 32 bytes per vertex. */
    float vb[5 * 8];
    memset(vb, 0, sizeof vb);
    assert_int_equal(fm_mesh_get_positions(mesh, vb, 32), FM_OK);
    assert_int_equal(fm_mesh_compute_normals(mesh, vb, 32, vb + 4, 32), FM_OK);
    for (int i = 0; i < 5; i++) {
        assert_memory_equal(vb + 8 * i, two_planes + 3 * i, 12);
        assert_memory_equal(vb + 8 * i + 4, want + 3 * i, 12);
    }
    fm_mesh_destroy(mesh);
}

static void mesh_normals_reject_bad_arguments_writing_nothing(void **state)
{
    (void)state;
    fm_mesh *mesh = square_mesh(0, 0, 0);
    float pos[4 * 3];
    assert_int_equal(fm_mesh_get_positions(mesh, pos, 12), FM_OK);
    unsigned char *buf = patterned(4 * 32);
    float *out = (float *)(void *)buf;
    assert_int_equal(fm_mesh_compute_normals(NULL, NULL, 0, out, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, NULL, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, out, 8), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, out, 14), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_mesh_compute_normals(mesh, pos, 8, out, 12), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_mesh_compute_normals(mesh, pos, 14, out, 12), FM_ERR_BAD_STRIDE);
    assert_untouched(buf, 0, 4 * 32);
    free(buf);
    fm_mesh_destroy(mesh);
}

/* ---------------------------------------------------------------------------------------------
 * Groups and landmarks */

static void mesh_groups_are_sorted_with_parallel_weights(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    fm_mesh *mesh = create_ok(&f.desc);
    assert_int_equal(fm_test_mesh_info(mesh).group_count, 2);

    /* jaw was given as {2: 0.5, 0: 1, 1: 0.25}. */
    fm_vertex_group_desc g = fm_test_group_at(mesh, 0);
    assert_string_equal(g.name, "jaw");
    assert_int_equal(g.count, 3);
    assert_non_null(g.vertices);
    assert_non_null(g.weights);
    assert_int_equal(g.vertices[0], 0);
    assert_int_equal(g.vertices[1], 1);
    assert_int_equal(g.vertices[2], 2);
    assert_float_exact(g.weights[0], 1.0f);
    assert_float_exact(g.weights[1], 0.25f);
    assert_float_exact(g.weights[2], 0.5f);

    /* lips was given as {4, 3} without weights: every weight is 1. */
    g = fm_test_group_at(mesh, 1);
    assert_string_equal(g.name, "lips");
    assert_int_equal(g.count, 2);
    assert_non_null(g.weights);
    assert_int_equal(g.vertices[0], 3);
    assert_int_equal(g.vertices[1], 4);
    assert_float_exact(g.weights[0], 1.0f);
    assert_float_exact(g.weights[1], 1.0f);

    /* Past the last group: out of range, nothing written. */
    fm_vertex_group_desc untouched = {"x", NULL, NULL, 77};
    g = untouched;
    assert_int_equal(fm_mesh_get_group(mesh, 2, &g), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_mesh_get_group(mesh, UINT32_MAX, &g), FM_ERR_INDEX_RANGE);
    assert_ptr_equal(g.name, untouched.name);
    assert_null(g.vertices);
    assert_null(g.weights);
    assert_int_equal(g.count, 77);
    assert_int_equal(fm_mesh_get_group(mesh, 0, NULL), FM_ERR_INVALID_ARG);
    fm_mesh_destroy(mesh);
}

static void mesh_group_weights_accept_both_ends_of_the_range(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.jaw_weights[0] = 0.0f;
    f.jaw_weights[1] = 1.0f;
    f.jaw_weights[2] = -0.0f;
    fm_mesh *mesh = create_ok(&f.desc);
    const float *w = fm_test_group_at(mesh, 0).weights;
    /* sorted: vertex 0 had 1, vertex 1 had -0, vertex 2 had 0 */
    assert_float_exact(w[0], 1.0f);
    assert_float_exact(w[1], 0.0f);
    assert_float_exact(w[2], 0.0f);
    fm_mesh_destroy(mesh);
}

static void mesh_empty_groups_are_allowed(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    /* Every group empty: no vertices array at all. */
    f.groups[0].vertices = NULL;
    f.groups[0].weights = NULL;
    f.groups[0].count = 0;
    f.groups[1].count = 0;
    fm_mesh *mesh = create_ok(&f.desc);
    assert_int_equal(fm_test_mesh_info(mesh).group_count, 2);
    assert_int_equal(fm_test_group_at(mesh, 0).count, 0);
    assert_int_equal(fm_test_group_at(mesh, 1).count, 0);
    uint32_t g = 99;
    assert_int_equal(fm_mesh_find_group(mesh, "lips", &g), FM_OK);
    assert_int_equal(g, 1);
    fm_mesh_destroy(mesh);
}

static void mesh_find_group_by_name(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    fm_mesh *mesh = create_ok(&f.desc);
    uint32_t g = 99;
    assert_int_equal(fm_mesh_find_group(mesh, "lips", &g), FM_OK);
    assert_int_equal(g, 1);
    assert_int_equal(fm_mesh_find_group(mesh, "jaw", &g), FM_OK);
    assert_int_equal(g, 0);
    g = 99;
    assert_int_equal(fm_mesh_find_group(mesh, "nose", &g), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_mesh_find_group(mesh, "Jaw", &g), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_mesh_find_group(mesh, "ja", &g), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_mesh_find_group(mesh, "", &g), FM_ERR_NOT_FOUND);
    assert_int_equal(g, 99);
    assert_int_equal(fm_mesh_find_group(mesh, NULL, &g), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_find_group(mesh, "jaw", NULL), FM_ERR_INVALID_ARG);
    /* A landmark's name is not a group's. */
    assert_int_equal(fm_mesh_find_group(mesh, "chin", &g), FM_ERR_NOT_FOUND);
    fm_mesh_destroy(mesh);
}

static void mesh_landmarks_by_index_and_name(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    fm_mesh *mesh = create_ok(&f.desc);
    assert_int_equal(fm_test_mesh_info(mesh).landmark_count, 2);
    assert_string_equal(landmark_at(mesh, 0).name, "chin");
    assert_string_equal(landmark_at(mesh, 1).name, "nose_tip");
    assert_int_equal(landmark_at(mesh, 0).vertex, 0);
    assert_int_equal(landmark_at(mesh, 1).vertex, 4);
    /* The names point into the mesh, not at the caller's strings. */
    assert_ptr_not_equal(landmark_at(mesh, 0).name, f.landmarks[0].name);
    fm_landmark_desc untouched = {"x", 77}, lm = untouched;
    assert_int_equal(fm_mesh_get_landmark(mesh, 2, &lm), FM_ERR_INDEX_RANGE);
    assert_ptr_equal(lm.name, untouched.name);
    assert_int_equal(lm.vertex, 77);
    assert_int_equal(fm_mesh_get_landmark(mesh, 0, NULL), FM_ERR_INVALID_ARG);
    uint32_t v = 99;
    assert_int_equal(fm_mesh_find_landmark(mesh, "nose_tip", &v), FM_OK);
    assert_int_equal(v, 4);
    assert_int_equal(fm_mesh_find_landmark(mesh, "chin", &v), FM_OK);
    assert_int_equal(v, 0);
    v = 99;
    assert_int_equal(fm_mesh_find_landmark(mesh, "nose", &v), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_mesh_find_landmark(mesh, "jaw", &v), FM_ERR_NOT_FOUND);
    assert_int_equal(v, 99);
    assert_int_equal(fm_mesh_find_landmark(mesh, NULL, &v), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_find_landmark(mesh, "chin", NULL), FM_ERR_INVALID_ARG);
    fm_mesh_destroy(mesh);
}

static void mesh_group_and_landmark_may_share_a_name(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.landmarks[0].name = "jaw";
    fm_mesh *mesh = create_ok(&f.desc);
    uint32_t g, v;
    assert_int_equal(fm_mesh_find_group(mesh, "jaw", &g), FM_OK);
    assert_int_equal(fm_mesh_find_landmark(mesh, "jaw", &v), FM_OK);
    assert_int_equal(g, 0);
    assert_int_equal(v, 0);
    fm_mesh_destroy(mesh);
}

/* ---------------------------------------------------------------------------------------------
 * Rejections: each breaks one thing in the fixture. */

static void mesh_rejects_no_vertices(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.vertex_count = 0;
    expect_rejected(&f.desc, FM_ERR_NO_VERTICES, "no vertices", NULL);
}

static void mesh_rejects_too_many_vertices(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    /* Refused before any position is read. */
    f.desc.vertex_count = UINT32_MAX;
    expect_rejected(&f.desc, FM_ERR_TOO_LARGE, "4294967295", NULL);
}

static void mesh_rejects_null_positions(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.positions = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "positions", NULL);
}

static void mesh_rejects_position_stride_8_and_14(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.position_stride = 8;
    expect_rejected(&f.desc, FM_ERR_BAD_STRIDE, "position_stride", "8");
    f.desc.position_stride = 14;
    expect_rejected(&f.desc, FM_ERR_BAD_STRIDE, "position_stride", "14");
    f.desc.position_stride = 0;
    expect_rejected(&f.desc, FM_ERR_BAD_STRIDE, "position_stride", "0");
}

static void mesh_rejects_nan_coordinate(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.positions[3 * 3 + 1] = NAN;
    expect_rejected(&f.desc, FM_ERR_NOT_FINITE, "vertex 3", NULL);
}

static void mesh_rejects_infinite_coordinate(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.positions[4 * 3 + 2] = -INFINITY;
    expect_rejected(&f.desc, FM_ERR_NOT_FINITE, "vertex 4", NULL);
    fixture_init(&f);
    f.positions[0] = INFINITY;
    expect_rejected(&f.desc, FM_ERR_NOT_FINITE, "vertex 0", NULL);
}

static void mesh_rejects_index_out_of_range(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.indices[6] = 5; /* the triangle's third corner; 5 vertices */
    expect_rejected(&f.desc, FM_ERR_INDEX_RANGE, "polygon 1", "5");
    fixture_init(&f);
    f.indices[0] = UINT32_MAX;
    expect_rejected(&f.desc, FM_ERR_INDEX_RANGE, "polygon 0", "4294967295");
}

static void mesh_rejects_polygon_with_two_corners(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.sizes[0] = 2;
    f.sizes[1] = 5; /* keeps the corner total at 7 */
    expect_rejected(&f.desc, FM_ERR_DEGENERATE, "polygon 0", "2 corners");
    fixture_init(&f);
    f.sizes[1] = 0;
    f.desc.index_count = 4;
    expect_rejected(&f.desc, FM_ERR_DEGENERATE, "polygon 1", NULL);
}

static void mesh_rejects_polygon_with_fewer_than_3_distinct_vertices(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.indices[4] = 0;
    f.indices[5] = 0;
    f.indices[6] = 1; /* triangle (0 0 1) */
    expect_rejected(&f.desc, FM_ERR_DEGENERATE, "polygon 1", NULL);
    fixture_init(&f);
    for (int k = 0; k < 4; k++)
        f.indices[k] = 4; /* quad (4 4 4 4) */
    expect_rejected(&f.desc, FM_ERR_DEGENERATE, "polygon 0", NULL);
    fixture_init(&f);
    f.indices[0] = 2;
    f.indices[1] = 3;
    f.indices[2] = 2;
    f.indices[3] = 3; /* quad (2 3 2 3): four corners, two vertices */
    expect_rejected(&f.desc, FM_ERR_DEGENERATE, "polygon 0", NULL);
}

static void mesh_rejects_index_count_mismatch(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.index_count = 6;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "index_count", "7");
    f.desc.index_count = 8;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "index_count", "8");
    /* Triangles by default: 2 polygons need 6 indices, not 7. */
    fixture_init(&f);
    f.desc.polygon_sizes = NULL;
    f.desc.corner_uvs = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "index_count", "6");
}

static void mesh_rejects_null_indices(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.indices = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "indices", NULL);
}

static void mesh_rejects_struct_size_under_4(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.struct_size = 0;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "desc->struct_size is 0", NULL);
    f.desc.struct_size = 3;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "desc->struct_size is 3", NULL);
}

/* A descriptor from a newer header: this one's fields, then one this library does not know. */
typedef struct newer_mesh_desc {
    fm_mesh_desc known;
    uint64_t future;
} newer_mesh_desc;

static void mesh_takes_a_larger_struct_size_only_with_a_zero_tail(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    newer_mesh_desc newer;
    memset(&newer, 0, sizeof newer);
    newer.known = f.desc;
    newer.known.struct_size = (uint32_t)sizeof newer;
    fm_mesh *mesh = create_ok(&newer.known);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 5);
    fm_mesh_destroy(mesh);

    /* A field this library cannot honour must not be dropped silently. */
    newer.future = 1;
    fm_error err;
    mesh = &sentinel_mesh;
    assert_int_equal(fm_mesh_create(&newer.known, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_null(mesh);
    assert_int_equal(err.code, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_mesh_create: desc sets byte"));
}

static void mesh_with_a_truncated_struct_size_takes_defaults_past_it(void **state)
{
    (void)state;
    /* struct_size ends before allocator: the garbage there is never read, so the mesh is made
     * with malloc (a counting allocator would be called). */
    fixture f;
    fixture_init(&f);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    f.desc.allocator = &ta.hooks;
    f.desc.struct_size = (uint32_t)offsetof(fm_mesh_desc, allocator);
    fm_mesh *mesh = create_ok(&f.desc);
    assert_int_equal(ta.calls, 0);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.vertex_count, 5);
    assert_int_equal(info.landmark_count, 2);
    fm_mesh_destroy(mesh);

    /* Ending before the landmarks: the mesh has none (the default), though the fields behind
     * struct_size name two. */
    f.desc.allocator = (const fm_allocator *)(uintptr_t)0x10; /* never dereferenced */
    f.desc.struct_size = (uint32_t)offsetof(fm_mesh_desc, landmarks);
    mesh = create_ok(&f.desc);
    info = fm_test_mesh_info(mesh);
    assert_int_equal(info.landmark_count, 0);
    assert_int_equal(info.group_count, 2);
    fm_mesh_destroy(mesh);

    /* Ending inside positions' pointer: whole fields only, so positions is NULL. */
    f.desc.struct_size = (uint32_t)offsetof(fm_mesh_desc, positions) + 4;
    fm_error err;
    mesh = &sentinel_mesh;
    assert_int_equal(fm_mesh_create(&f.desc, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_null(mesh);
    assert_string_equal(err.message, "fm_mesh_create: positions is NULL");
}

static void mesh_null_desc_is_the_empty_mesh_and_null_out_is_rejected(void **state)
{
    (void)state;
    fm_error err;
    memset(&err, 0, sizeof err);
    fm_mesh *mesh = &sentinel_mesh;
    assert_int_equal(fm_mesh_create(NULL, &mesh, &err), FM_ERR_NO_VERTICES);
    assert_null(mesh);
    assert_int_equal(err.code, FM_ERR_NO_VERTICES);
    assert_string_equal(err.message, "fm_mesh_create: the mesh has no vertices");

    fixture f;
    fixture_init(&f);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    f.desc.allocator = &ta.hooks;
    memset(&err, 0, sizeof err);
    assert_int_equal(fm_mesh_create(&f.desc, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(err.code, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "out_mesh"));
    assert_int_equal(ta.calls, 0);
    assert_int_equal(fm_mesh_create(NULL, NULL, NULL), FM_ERR_INVALID_ARG);
}

/* Room for a copy of any fixture array 2 bytes past a 4-byte boundary (malloc aligns to more). */
typedef struct odd_copy {
    unsigned char *block;
    void *at; /* block + 2 */
} odd_copy;

static odd_copy misaligned_copy(const void *array, size_t size)
{
    odd_copy c;
    c.block = malloc(size + 2);
    assert_non_null(c.block);
    c.at = c.block + 2;
    memcpy(c.at, array, size);
    return c;
}

static void mesh_rejects_misaligned_arrays(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    odd_copy c = misaligned_copy(f.positions, sizeof f.positions);
    f.desc.positions = c.at;
    expect_rejected(&f.desc, FM_ERR_MISALIGNED, "positions must be 4-byte aligned", NULL);
    /* A bad stride is named before the address. */
    f.desc.position_stride = 14;
    expect_rejected(&f.desc, FM_ERR_BAD_STRIDE, "position_stride", "14");
    free(c.block);

    fixture_init(&f);
    c = misaligned_copy(f.indices, sizeof f.indices);
    f.desc.indices = c.at;
    expect_rejected(&f.desc, FM_ERR_MISALIGNED, "indices must be 4-byte aligned", NULL);
    free(c.block);

    fixture_init(&f);
    c = misaligned_copy(f.sizes, sizeof f.sizes);
    f.desc.polygon_sizes = c.at;
    expect_rejected(&f.desc, FM_ERR_MISALIGNED, "polygon_sizes must be 4-byte aligned", NULL);
    free(c.block);

    fixture_init(&f);
    c = misaligned_copy(f.uvs, sizeof f.uvs);
    f.desc.corner_uvs = c.at;
    expect_rejected(&f.desc, FM_ERR_MISALIGNED, "corner_uvs must be 4-byte aligned", NULL);
    free(c.block);

    fixture_init(&f);
    c = misaligned_copy(f.jaw_vertices, sizeof f.jaw_vertices);
    f.groups[0].vertices = c.at;
    expect_rejected(&f.desc, FM_ERR_MISALIGNED, "group 'jaw'", "4-byte aligned");
    free(c.block);

    fixture_init(&f);
    c = misaligned_copy(f.jaw_weights, sizeof f.jaw_weights);
    f.groups[0].weights = c.at;
    expect_rejected(&f.desc, FM_ERR_MISALIGNED, "group 'jaw'", "4-byte aligned");
    free(c.block);
}

static void mesh_positions_and_normals_reject_misaligned_buffers_writing_nothing(void **state)
{
    (void)state;
    fm_mesh *mesh = square_mesh(0, 0, 0);
    const size_t size = 4 * 32 + 8;
    unsigned char *buf = patterned(size), *out_buf = patterned(size);
    float *odd = (float *)(void *)(buf + 2), *out = (float *)(void *)out_buf;
    assert_int_equal(fm_mesh_get_positions(mesh, odd, 12), FM_ERR_MISALIGNED);
    assert_int_equal(fm_mesh_get_positions(mesh, odd, 16), FM_ERR_MISALIGNED);
    assert_int_equal(fm_mesh_get_positions(mesh, odd, 14), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 0, odd, 12), FM_ERR_MISALIGNED);
    assert_untouched(buf, 0, size);
    /* Posed positions at an odd address: the normals' buffer stays as it was. */
    assert_int_equal(fm_mesh_compute_normals(mesh, odd, 12, out, 12), FM_ERR_MISALIGNED);
    assert_int_equal(fm_mesh_compute_normals(mesh, odd, 13, out, 12), FM_ERR_BAD_STRIDE);
    assert_untouched(out_buf, 0, size);
    free(buf);
    free(out_buf);
    fm_mesh_destroy(mesh);
}

static void mesh_rejects_non_finite_uv(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.uvs[2 * 2 + 1] = NAN; /* corner 2's v */
    expect_rejected(&f.desc, FM_ERR_NOT_FINITE, "corner 2", "uv");
    fixture_init(&f);
    f.uvs[13] = INFINITY; /* the last corner's v */
    expect_rejected(&f.desc, FM_ERR_NOT_FINITE, "corner 6", "uv");
}

static void mesh_rejects_duplicate_group_name(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.groups[1].name = "jaw";
    expect_rejected(&f.desc, FM_ERR_DUPLICATE_NAME, "'jaw'", "groups[1]");
}

static void mesh_rejects_duplicate_landmark_name(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.landmarks[1].name = "chin";
    expect_rejected(&f.desc, FM_ERR_DUPLICATE_NAME, "'chin'", "landmarks[1]");
}

static void mesh_rejects_group_vertex_out_of_range(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.lips_vertices[1] = 5;
    expect_rejected(&f.desc, FM_ERR_INDEX_RANGE, "'lips'", "5");
}

static void mesh_rejects_group_weight_outside_0_1(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.jaw_weights[1] = 1.5f;
    expect_rejected(&f.desc, FM_ERR_RANGE, "'jaw'", "1.5");
    f.jaw_weights[1] = -0.25f;
    expect_rejected(&f.desc, FM_ERR_RANGE, "'jaw'", "-0.25");
    f.jaw_weights[1] = NAN;
    expect_rejected(&f.desc, FM_ERR_NOT_FINITE, "'jaw'", NULL);
}

static void mesh_rejects_vertex_listed_twice_in_group(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.jaw_vertices[2] = 2; /* {2, 0, 2} */
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "'jaw'", "twice");
    fixture_init(&f);
    f.lips_vertices[0] = 3; /* {3, 3} */
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "'lips'", "3 twice");
}

static void mesh_rejects_empty_group_name(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.groups[1].name = "";
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "groups[1]", "name");
    f.groups[1].name = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "groups[1]", "name");
}

static void mesh_rejects_bad_group_arrays(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.desc.groups = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "groups", NULL);
    fixture_init(&f);
    f.groups[0].vertices = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "'jaw'", "vertices");
}

static void mesh_rejects_bad_landmarks(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    f.landmarks[0].name = "";
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "landmarks[0]", "name");
    f.landmarks[0].name = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "landmarks[0]", "name");
    fixture_init(&f);
    f.landmarks[1].vertex = 5;
    expect_rejected(&f.desc, FM_ERR_INDEX_RANGE, "'nose_tip'", "5");
    fixture_init(&f);
    f.desc.landmarks = NULL;
    expect_rejected(&f.desc, FM_ERR_INVALID_ARG, "landmarks", NULL);
}

/* ---------------------------------------------------------------------------------------------
 * Allocation, destruction, NULL handling, layout */

static void mesh_create_survives_every_allocation_failure(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    long n;
    for (n = 1; n < 100; n++) {
        fm_test_alloc ta;
        fm_test_alloc_init(&ta, n);
        f.desc.allocator = &ta.hooks;
        fm_error err;
        memset(&err, 0, sizeof err);
        fm_mesh *mesh = &sentinel_mesh;
        fm_result r = fm_mesh_create(&f.desc, &mesh, &err);
        if (r == FM_OK) {
            /* The first run in which no allocation failed. */
            assert_true(ta.calls < n);
            assert_true(ta.live_blocks > 0);
            fm_mesh_destroy(mesh);
            assert_int_equal(ta.live_blocks, 0);
            assert_int_equal(ta.live_bytes, 0);
            break;
        }
        assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
        assert_int_equal(err.code, FM_ERR_OUT_OF_MEMORY);
        assert_true(err.message[0] != '\0');
        assert_null(mesh);
        assert_int_equal(ta.live_blocks, 0);
        assert_int_equal(ta.live_bytes, 0);
    }
    assert_true(n > 1);   /* at least one failure was injected */
    assert_true(n < 100); /* and creation eventually succeeded */
}

static void mesh_uses_and_copies_the_allocator(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_allocator hooks = ta.hooks;
    f.desc.allocator = &hooks;
    fm_mesh *mesh = create_ok(&f.desc);
    assert_true(ta.calls > 0);
    assert_true(ta.live_blocks > 0);
    /* The descriptor's allocator was copied: clobbering the caller's struct changes nothing. */
    memset(&hooks, 0, sizeof hooks);
    fm_mesh_destroy(mesh);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
}

static void mesh_destroy_null_is_a_no_op(void **state)
{
    (void)state;
    fm_mesh_destroy(NULL);
}

static void mesh_queries_on_null_return_invalid_arg_and_write_nothing(void **state)
{
    (void)state;
    float buf[16];
    uint32_t u = 99;
    fm_mesh_info info, before;
    memset(&info, 0x5a, sizeof info);
    info.struct_size = sizeof info;
    memcpy(&before, &info, sizeof info);
    fm_vertex_group_desc g = {"x", NULL, NULL, 77};
    fm_landmark_desc lm = {"x", 77};
    assert_int_equal(fm_mesh_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_memory_equal(&info, &before, sizeof info);
    assert_int_equal(fm_mesh_get_positions(NULL, buf, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_compute_normals(NULL, NULL, 0, buf, 12), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_get_group(NULL, 0, &g), FM_ERR_INVALID_ARG);
    assert_int_equal(g.count, 77);
    assert_int_equal(fm_mesh_find_group(NULL, "jaw", &u), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_get_landmark(NULL, 0, &lm), FM_ERR_INVALID_ARG);
    assert_int_equal(lm.vertex, 77);
    assert_int_equal(fm_mesh_find_landmark(NULL, "chin", &u), FM_ERR_INVALID_ARG);
    assert_int_equal(u, 99);

    /* NULL output pointers on a real mesh. */
    fm_mesh *mesh = square_mesh(0, 0, 0);
    assert_int_equal(fm_mesh_get_info(mesh, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_get_group(mesh, 0, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_mesh_get_landmark(mesh, 0, NULL), FM_ERR_INVALID_ARG);
    fm_mesh_destroy(mesh);
}

static void mesh_info_rejects_a_struct_size_under_4(void **state)
{
    (void)state;
    fm_mesh *mesh = square_mesh(0, 0, 0);
    const uint32_t sizes[2] = {0, 3};
    for (size_t k = 0; k < COUNT_OF(sizes); k++) {
        fm_mesh_info info, before;
        memset(&info, 0x5a, sizeof info);
        info.struct_size = sizes[k];
        memcpy(&before, &info, sizeof info);
        assert_int_equal(fm_mesh_get_info(mesh, &info), FM_ERR_INVALID_ARG);
        assert_memory_equal(&info, &before, sizeof info);
    }
    fm_mesh_destroy(mesh);
}

static void mesh_info_with_a_small_struct_size_writes_nothing_past_it(void **state)
{
    (void)state;
    fixture f;
    fixture_init(&f);
    fm_mesh *mesh = create_ok(&f.desc);
    fm_mesh_info full = fm_test_mesh_info(mesh);
    /* A caller built against an older header knows only the counts. */
    const size_t small = offsetof(fm_mesh_info, bounds_min);
    unsigned char *buf = patterned(sizeof(fm_mesh_info) + 16);
    const uint32_t size = (uint32_t)small;
    memcpy(buf, &size, sizeof size);
    assert_int_equal(fm_mesh_get_info(mesh, (fm_mesh_info *)(void *)buf), FM_OK);
    uint32_t kept;
    memcpy(&kept, buf, sizeof kept);
    assert_int_equal(kept, small); /* struct_size stays the caller's */
    assert_memory_equal(buf + 4, (const unsigned char *)&full + 4, small - 4); /* the counts */
    assert_untouched(buf, small, sizeof(fm_mesh_info) + 16);
    free(buf);

    /* A caller built against a newer header: the library fills what it knows, the rest stays. */
    buf = patterned(sizeof(fm_mesh_info) + 16);
    const uint32_t larger = (uint32_t)sizeof(fm_mesh_info) + 16;
    memcpy(buf, &larger, sizeof larger);
    assert_int_equal(fm_mesh_get_info(mesh, (fm_mesh_info *)(void *)buf), FM_OK);
    assert_memory_equal(buf + 4, (const unsigned char *)&full + 4, sizeof full - 4);
    assert_untouched(buf, sizeof(fm_mesh_info), sizeof(fm_mesh_info) + 16);
    free(buf);
    fm_mesh_destroy(mesh);
}

static void mesh_positions_are_64_byte_aligned_and_padded(void **state)
{
    (void)state;
    const uint32_t counts[6] = {3, 15, 16, 17, 33, 100};
    for (int k = 0; k < 6; k++) {
        uint32_t n = counts[k];
        float *pos = malloc(sizeof(float) * 3 * n);
        assert_non_null(pos);
        for (uint32_t i = 0; i < 3 * n; i++)
            pos[i] = (float)i + 0.5f;
        const uint32_t tri[3] = {0, 1, 2};
        for (int with_hooks = 0; with_hooks < 2; with_hooks++) {
            fm_test_alloc ta;
            fm_test_alloc_init(&ta, 0);
            fm_mesh_desc d;
            fm_mesh_desc_default(&d);
            d.vertex_count = n;
            d.positions = pos;
            d.polygon_count = 1;
            d.indices = tri;
            d.index_count = 3;
            d.allocator = with_hooks ? &ta.hooks : NULL;
            fm_mesh *mesh = create_ok(&d);
            assert_int_equal((uintptr_t)mesh->x % 64, 0);
            assert_int_equal((uintptr_t)mesh->y % 64, 0);
            assert_int_equal((uintptr_t)mesh->z % 64, 0);
            assert_int_equal(mesh->padded_count % 16, 0);
            assert_in_range(mesh->padded_count, n, n + 15);
            for (uint32_t i = 0; i < n; i++) {
                assert_float_exact(mesh->x[i], pos[3 * i]);
                assert_float_exact(mesh->y[i], pos[3 * i + 1]);
                assert_float_exact(mesh->z[i], pos[3 * i + 2]);
            }
            /* Padding lanes hold zeros, so a full-width SIMD pass computes on finite values. */
            for (uint32_t i = n; i < mesh->padded_count; i++) {
                assert_float_exact(mesh->x[i], 0.0f);
                assert_float_exact(mesh->y[i], 0.0f);
                assert_float_exact(mesh->z[i], 0.0f);
            }
            fm_mesh_destroy(mesh);
            assert_int_equal(ta.live_blocks, 0);
        }
        free(pos);
    }
}

static void mesh_round_trips_random_positions(void **state)
{
    (void)state;
    /* Random finite bit patterns from a fixed-seed xorshift, read back bit for bit. */
    enum { N = 1000 };
    float *pos = malloc(sizeof(float) * 3 * N);
    float *got = malloc(sizeof(float) * 3 * N);
    assert_non_null(pos);
    assert_non_null(got);
    uint32_t s = 0x9e3779b9u;
    for (uint32_t i = 0; i < 3 * N; i++) {
        float v;
        do {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            v = fm_test_float(s);
        } while (!isfinite(v));
        pos[i] = v;
    }
    const uint32_t tri[3] = {0, 1, 2};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = N;
    d.positions = pos;
    d.polygon_count = 1;
    d.indices = tri;
    d.index_count = 3;
    fm_mesh *mesh = create_ok(&d);
    assert_int_equal(fm_mesh_get_positions(mesh, got, 12), FM_OK);
    assert_memory_equal(got, pos, sizeof(float) * 3 * N);
    fm_mesh_destroy(mesh);
    free(pos);
    free(got);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(mesh_desc_default_is_empty_with_stride_12),
        cmocka_unit_test(mesh_triangle_has_its_counts_and_one_polygon),
        cmocka_unit_test(mesh_quad_is_one_polygon_of_four_corners),
        cmocka_unit_test(mesh_ngons_keep_their_first_and_size),
        cmocka_unit_test(mesh_copies_caller_arrays),
        cmocka_unit_test(mesh_positions_read_back_bit_exact_at_strides_12_16_32),
        cmocka_unit_test(mesh_reads_input_positions_at_stride_16),
        cmocka_unit_test(mesh_get_positions_rejects_bad_stride_and_null),
        cmocka_unit_test(mesh_bounds_are_the_box_of_every_vertex),
        cmocka_unit_test(mesh_bounds_of_points_off_the_origin_do_not_reach_it),
        cmocka_unit_test(mesh_normals_of_unit_square_point_up_z),
        cmocka_unit_test(mesh_normals_flip_with_reversed_winding),
        cmocka_unit_test(mesh_normals_are_area_weighted_at_a_shared_vertex),
        cmocka_unit_test(mesh_normals_follow_posed_positions),
        cmocka_unit_test(mesh_normal_of_unused_or_zero_area_vertex_is_zero),
        cmocka_unit_test(mesh_normals_stay_finite_when_the_newell_sum_overflows),
        cmocka_unit_test(mesh_normals_at_stride_32_leave_other_bytes_alone),
        cmocka_unit_test(mesh_normals_can_share_an_interleaved_buffer_with_positions),
        cmocka_unit_test(mesh_normals_reject_bad_arguments_writing_nothing),
        cmocka_unit_test(mesh_groups_are_sorted_with_parallel_weights),
        cmocka_unit_test(mesh_group_weights_accept_both_ends_of_the_range),
        cmocka_unit_test(mesh_empty_groups_are_allowed),
        cmocka_unit_test(mesh_find_group_by_name),
        cmocka_unit_test(mesh_landmarks_by_index_and_name),
        cmocka_unit_test(mesh_group_and_landmark_may_share_a_name),
        cmocka_unit_test(mesh_rejects_no_vertices),
        cmocka_unit_test(mesh_rejects_too_many_vertices),
        cmocka_unit_test(mesh_rejects_null_positions),
        cmocka_unit_test(mesh_rejects_position_stride_8_and_14),
        cmocka_unit_test(mesh_rejects_nan_coordinate),
        cmocka_unit_test(mesh_rejects_infinite_coordinate),
        cmocka_unit_test(mesh_rejects_index_out_of_range),
        cmocka_unit_test(mesh_rejects_polygon_with_two_corners),
        cmocka_unit_test(mesh_rejects_polygon_with_fewer_than_3_distinct_vertices),
        cmocka_unit_test(mesh_rejects_index_count_mismatch),
        cmocka_unit_test(mesh_rejects_null_indices),
        cmocka_unit_test(mesh_rejects_struct_size_under_4),
        cmocka_unit_test(mesh_takes_a_larger_struct_size_only_with_a_zero_tail),
        cmocka_unit_test(mesh_with_a_truncated_struct_size_takes_defaults_past_it),
        cmocka_unit_test(mesh_null_desc_is_the_empty_mesh_and_null_out_is_rejected),
        cmocka_unit_test(mesh_rejects_misaligned_arrays),
        cmocka_unit_test(mesh_positions_and_normals_reject_misaligned_buffers_writing_nothing),
        cmocka_unit_test(mesh_rejects_non_finite_uv),
        cmocka_unit_test(mesh_rejects_duplicate_group_name),
        cmocka_unit_test(mesh_rejects_duplicate_landmark_name),
        cmocka_unit_test(mesh_rejects_group_vertex_out_of_range),
        cmocka_unit_test(mesh_rejects_group_weight_outside_0_1),
        cmocka_unit_test(mesh_rejects_vertex_listed_twice_in_group),
        cmocka_unit_test(mesh_rejects_empty_group_name),
        cmocka_unit_test(mesh_rejects_bad_group_arrays),
        cmocka_unit_test(mesh_rejects_bad_landmarks),
        cmocka_unit_test(mesh_create_survives_every_allocation_failure),
        cmocka_unit_test(mesh_uses_and_copies_the_allocator),
        cmocka_unit_test(mesh_destroy_null_is_a_no_op),
        cmocka_unit_test(mesh_queries_on_null_return_invalid_arg_and_write_nothing),
        cmocka_unit_test(mesh_info_rejects_a_struct_size_under_4),
        cmocka_unit_test(mesh_info_with_a_small_struct_size_writes_nothing_past_it),
        cmocka_unit_test(mesh_positions_are_64_byte_aligned_and_padded),
        cmocka_unit_test(mesh_round_trips_random_positions),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
