/* Tests of lib/mesh/io_obj.c: the OBJ reader and writer. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* ---------------------------------------------------------------------------------------------
 * Helpers */

/* Parses size bytes of text from an exact-size heap copy, so that a read past the end shows up
 * under valgrind and the sanitizers. */
static fm_result parse_bytes(const char *text, size_t size, const fm_allocator *allocator,
                             fm_mesh **mesh, fm_error *err)
{
    char *copy = malloc(size ? size : 1);
    assert_non_null(copy);
    if (size)
        memcpy(copy, text, size);
    fm_obj_read_desc desc;
    fm_obj_read_desc_default(&desc);
    desc.allocator = allocator;
    fm_result r = fm_obj_parse(copy, size, "t.obj", &desc, mesh, err);
    free(copy);
    return r;
}

static fm_mesh *parse_ok(const char *text)
{
    fm_error err;
    fm_mesh *mesh = NULL;
    fm_result r = parse_bytes(text, strlen(text), NULL, &mesh, &err);
    if (r != FM_OK)
        print_message("unexpected failure: %s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    assert_non_null(mesh);
    return mesh;
}

/* The parse must fail with exactly this code, position and message (which includes the
 * "t.obj:line:column: " prefix). */
static void expect_error(const char *text, size_t size, fm_result code, uint32_t line,
                         uint32_t column, const char *message)
{
    fm_error err;
    fm_mesh *mesh = (fm_mesh *)(void *)&err; /* must be reset to NULL */
    fm_result r = parse_bytes(text, size, NULL, &mesh, &err);
    assert_int_equal(r, code);
    assert_null(mesh);
    assert_int_equal(err.code, code);
    assert_int_equal(err.line, line);
    assert_int_equal(err.column, column);
    assert_string_equal(err.message, message);
}

static void expect_error_str(const char *text, fm_result code, uint32_t line, uint32_t column,
                             const char *message)
{
    expect_error(text, strlen(text), code, line, column, message);
}

static void get_positions(const fm_mesh *mesh, float *out)
{
    assert_int_equal(fm_mesh_get_positions(mesh, out, 12), FM_OK);
}

static void assert_floats_exact(const float *got, const float *want, size_t count)
{
    for (size_t k = 0; k < count; k++)
        assert_float_exact(got[k], want[k]);
}

static void assert_polygon(const fm_mesh *mesh, uint32_t polygon, uint32_t first, uint32_t size)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_in_range(polygon, 0, info.polygon_count - 1);
    assert_int_equal(info.polygon_first[polygon], first);
    assert_int_equal(info.polygon_first[polygon + 1] - info.polygon_first[polygon], size);
}

static void assert_indices(const fm_mesh *mesh, const uint32_t *expected, uint32_t count)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    assert_int_equal(info.index_count, count);
    for (uint32_t k = 0; k < count; k++)
        assert_int_equal(info.indices[k], expected[k]);
}

static void assert_group(const fm_mesh *mesh, const char *name, const uint32_t *vertices,
                         uint32_t count)
{
    uint32_t g;
    assert_int_equal(fm_mesh_find_group(mesh, name, &g), FM_OK);
    fm_vertex_group_desc group = fm_test_group_at(mesh, g);
    assert_int_equal(group.count, count);
    for (uint32_t k = 0; k < count; k++) {
        assert_int_equal(group.vertices[k], vertices[k]);
        assert_float_exact(group.weights[k], 1.0f);
    }
}

/* A write sink into a growing heap buffer; it can be told to fail at its n-th call. */
typedef struct membuf {
    char *data;
    size_t size;
    size_t cap;
    int calls;
    int fail_at_call; /* 0: never */
} membuf;

static int32_t membuf_write(void *user, const void *data, size_t size)
{
    membuf *b = user;
    b->calls++;
    if (b->fail_at_call != 0 && b->calls == b->fail_at_call)
        return 1;
    if (b->size + size > b->cap) {
        size_t cap = b->cap ? b->cap : 256;
        while (cap < b->size + size)
            cap *= 2;
        char *grown = realloc(b->data, cap);
        if (!grown)
            return 1;
        b->data = grown;
        b->cap = cap;
    }
    memcpy(b->data + b->size, data, size);
    b->size += size;
    return 0;
}

/* Two meshes have the same vertices (bit for bit), polygons, indices and UVs (bit for bit). */
static void assert_same_geometry(const fm_mesh *a, const fm_mesh *b)
{
    fm_mesh_info ia = fm_test_mesh_info(a), ib = fm_test_mesh_info(b);
    uint32_t vc = ia.vertex_count;
    assert_int_equal(ib.vertex_count, vc);
    assert_int_equal(ib.polygon_count, ia.polygon_count);
    assert_int_equal(ib.index_count, ia.index_count);
    assert_memory_equal(ia.polygon_first, ib.polygon_first,
                        sizeof(uint32_t) * ((size_t)ia.polygon_count + 1));
    uint32_t ic = ia.index_count;
    if (ic)
        assert_memory_equal(ia.indices, ib.indices, ic * sizeof(uint32_t));
    float *pa = malloc(12 * (size_t)vc), *pb = malloc(12 * (size_t)vc);
    assert_non_null(pa);
    assert_non_null(pb);
    get_positions(a, pa);
    get_positions(b, pb);
    assert_memory_equal(pa, pb, 12 * (size_t)vc);
    free(pa);
    free(pb);
    assert_int_equal(ib.corner_uvs != NULL, ia.corner_uvs != NULL);
    if (ia.corner_uvs)
        assert_memory_equal(ia.corner_uvs, ib.corner_uvs, 8 * (size_t)ic);
}

/* Writes the mesh to memory and parses the text back. */
static fm_mesh *write_and_reparse(const fm_mesh *mesh)
{
    membuf out = {NULL, 0, 0, 0, 0};
    fm_error err;
    assert_int_equal(fm_obj_write(mesh, NULL, 0, membuf_write, &out, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    fm_mesh *again = NULL;
    fm_result r = parse_bytes(out.data, out.size, NULL, &again, &err);
    if (r != FM_OK)
        print_message("reparse failed: %s\n", err.message);
    assert_int_equal(r, FM_OK);
    free(out.data);
    return again;
}

/* Three vertices, three texture coordinates and a normal, ready for one face line. */
#define TRIANGLE "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
/* Six vertices and no faces. */
#define SIX "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n"

/* ---------------------------------------------------------------------------------------------
 * Reading */

static void positions_are_read_exactly_and_w_is_ignored(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("v 1 2 3\nv -4.5 0.25 1e-3 7\nv 0.1 -0 123456.789\nf 1 2 3\n");
    assert_int_equal(fm_test_mesh_info(m).vertex_count, 3);
    float p[9];
    get_positions(m, p);
    /* Decimal literals and the reader both round correctly to the nearest float: exact. */
    const float expected[9] = {1.0f, 2.0f, 3.0f, -4.5f, 0.25f, 1e-3f, 0.1f, -0.0f, 123456.789f};
    assert_floats_exact(p, expected, 9);
    assert_true(signbit(p[7]));
    fm_mesh_destroy(m);
}

static void vertex_colours_after_xyz_are_accepted_and_dropped(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("v 1 2 3 0.5 0.25 1\nv 4 5 6 0 0 0 1\nv 7 8 9\nf 1 2 3\n");
    float p[9];
    get_positions(m, p);
    const float expected[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    assert_memory_equal(p, expected, sizeof p);
    fm_mesh_destroy(m);
    /* Five numbers are neither x y z w nor a colour; eight are too many. */
    expect_error_str("v 1 2 3 4 5\n", FM_ERR_PARSE, 1, 12,
                     "t.obj:1:12: expected a number for the blue of 'v', found end of line");
    expect_error_str("v 1 2 3 4 5 6 7 8\n", FM_ERR_PARSE, 1, 17,
                     "t.obj:1:17: expected end of line after the 'v' data, found \"8\"");
}

static void vt_with_only_u_takes_v_as_zero(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.25\nvt 0.5 0.75 1\nf 1/1 2/2 3/1\n");
    const float *uv = fm_test_mesh_info(m).corner_uvs;
    assert_non_null(uv);
    const float expected[6] = {0.25f, 0.0f, 0.5f, 0.75f, 0.25f, 0.0f};
    assert_memory_equal(uv, expected, sizeof expected);
    fm_mesh_destroy(m);
}

static void corner_form_v_gives_indices_and_no_uvs(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 3 1 2\n");
    const uint32_t idx[3] = {2, 0, 1};
    assert_indices(m, idx, 3);
    assert_null(fm_test_mesh_info(m).corner_uvs);
    assert_null(fm_test_mesh_info(m).corner_uvs);
    fm_mesh_destroy(m);
}

static void corner_form_v_vt_keeps_one_uv_per_corner(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1/3 2/2 3/1\n");
    const uint32_t idx[3] = {0, 1, 2};
    assert_indices(m, idx, 3);
    assert_non_null(fm_test_mesh_info(m).corner_uvs);
    const float *uv = fm_test_mesh_info(m).corner_uvs;
    const float expected[6] = {0, 1, 1, 0, 0, 0};
    assert_floats_exact(uv, expected, 6);
    fm_mesh_destroy(m);
}

static void corner_form_v_vn_ignores_normals(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1//1 2//1 3//1\n");
    const uint32_t idx[3] = {0, 1, 2};
    assert_indices(m, idx, 3);
    assert_null(fm_test_mesh_info(m).corner_uvs);
    fm_mesh_destroy(m);
}

static void corner_form_v_vt_vn_keeps_uvs_and_ignores_normals(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 2/2/1 3/3/1 1/1/1\n");
    const uint32_t idx[3] = {1, 2, 0};
    assert_indices(m, idx, 3);
    const float *uv = fm_test_mesh_info(m).corner_uvs;
    assert_non_null(uv);
    const float expected[6] = {1, 0, 0, 1, 0, 0};
    assert_floats_exact(uv, expected, 6);
    fm_mesh_destroy(m);
}

static void negative_indices_count_back_from_the_last_defined(void **state)
{
    (void)state;
    /* -1 is the newest vertex at the face's line, so the same text means different vertices
     * after more v lines. vt indices are relative to the vt lines likewise. */
    fm_mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 0.5 0\nvt 1 1\n"
                          "f -4/-3 -3/-2 -2/-1\n"
                          "v 2 2 0\n"
                          "f -1 -2 -3\n");
    const uint32_t idx[6] = {0, 1, 2, 4, 3, 2};
    assert_indices(m, idx, 6);
    assert_null(fm_test_mesh_info(m).corner_uvs); /* the second face has no vt */
    fm_mesh_destroy(m);

    m = parse_ok(TRIANGLE "f -3/-1 -2/-2 -1/-3\n");
    const float expected[6] = {0, 1, 1, 0, 0, 0};
    const float *uv = fm_test_mesh_info(m).corner_uvs;
    assert_non_null(uv);
    assert_floats_exact(uv, expected, 6);
    fm_mesh_destroy(m);
}

static void quads_and_ngons_keep_their_polygon_sizes(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "f 1 2 3 4\nf 1 2 5 6 3 4\nf 2 5 6\n");
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 3);
    assert_polygon(m, 0, 0, 4);
    assert_polygon(m, 1, 4, 6);
    assert_polygon(m, 2, 10, 3);
    const uint32_t idx[13] = {0, 1, 2, 3, 0, 1, 4, 5, 2, 3, 1, 4, 5};
    assert_indices(m, idx, 13);
    fm_mesh_destroy(m);
}

static void g_groups_hold_the_sorted_vertices_of_the_faces_after_them(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "g lips\nf 3 1 2\nf 2 4 3\ng\nf 4 5 6\n");
    assert_int_equal(fm_test_mesh_info(m).group_count, 1);
    assert_string_equal(fm_test_group_at(m, 0).name, "lips");
    const uint32_t lips[4] = {0, 1, 2, 3};
    assert_group(m, "lips", lips, 4);
    fm_mesh_destroy(m);
}

static void g_with_several_names_adds_each_vertex_to_every_group(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "g a b\nf 1 2 3\ng b c\nf 3 4 5\n");
    assert_int_equal(fm_test_mesh_info(m).group_count, 3);
    assert_string_equal(fm_test_group_at(m, 0).name, "a");
    assert_string_equal(fm_test_group_at(m, 1).name, "b");
    assert_string_equal(fm_test_group_at(m, 2).name, "c");
    const uint32_t a[3] = {0, 1, 2}, b[5] = {0, 1, 2, 3, 4}, c[3] = {2, 3, 4};
    assert_group(m, "a", a, 3);
    assert_group(m, "b", b, 5);
    assert_group(m, "c", c, 3);
    fm_mesh_destroy(m);
}

static void a_group_name_seen_again_merges_into_the_same_group(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "g a\nf 1 2 3\ng b\nf 4 5 6\ng a a\nf 6 5 1\n");
    assert_int_equal(fm_test_mesh_info(m).group_count, 2);
    const uint32_t a[5] = {0, 1, 2, 4, 5}, b[3] = {3, 4, 5};
    assert_group(m, "a", a, 5);
    assert_group(m, "b", b, 3);
    fm_mesh_destroy(m);
}

static void groups_without_vertices_are_dropped(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "g unused\ng used\nf 1 2 3\ng never\no nothing\n");
    assert_int_equal(fm_test_mesh_info(m).group_count, 1);
    uint32_t g;
    assert_int_equal(fm_mesh_find_group(m, "unused", &g), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_mesh_find_group(m, "never", &g), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_mesh_find_group(m, "nothing", &g), FM_ERR_NOT_FOUND);
    const uint32_t used[3] = {0, 1, 2};
    assert_group(m, "used", used, 3);
    fm_mesh_destroy(m);
}

static void o_names_a_group_that_spans_the_g_groups_inside_it(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "o head\ng lips\nf 1 2 3\ng\nf 3 4 5\no\nf 4 5 6\n"
                              "o  Left Eye \nf 1 5 6\n");
    assert_int_equal(fm_test_mesh_info(m).group_count, 3);
    assert_string_equal(fm_test_group_at(m, 0).name, "head");
    assert_string_equal(fm_test_group_at(m, 1).name, "lips");
    assert_string_equal(fm_test_group_at(m, 2).name, "Left Eye");
    const uint32_t head[5] = {0, 1, 2, 3, 4}, lips[3] = {0, 1, 2}, eye[3] = {0, 4, 5};
    assert_group(m, "head", head, 5);
    assert_group(m, "lips", lips, 3);
    assert_group(m, "Left Eye", eye, 3);
    fm_mesh_destroy(m);
}

static void o_starts_without_the_previous_g_groups(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "g jaw\no chin\nf 1 2 3\n");
    assert_int_equal(fm_test_mesh_info(m).group_count, 1);
    const uint32_t chin[3] = {0, 1, 2};
    assert_group(m, "chin", chin, 3);
    fm_mesh_destroy(m);
}

static void comments_blank_lines_and_crlf_are_skipped(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("# header\r\n\r\nv 0 0 0 # trailing\r\n   \r\n#\r\nv 1 0 0\r\n"
                          "\tv 0 1 0#glued\r\n  f 1 2 3 # done\r\n# last\r\n");
    assert_int_equal(fm_test_mesh_info(m).vertex_count, 3);
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 1);
    float p[9];
    get_positions(m, p);
    assert_float_exact(p[7], 1.0f);
    assert_float_exact(p[8], 0.0f);
    fm_mesh_destroy(m);
    /* Positions in messages count CRLF as one line break. */
    expect_error_str("v 0 0 0\r\nv 1 0 0\r\nv x 0 0\r\n", FM_ERR_PARSE, 3, 3,
                     "t.obj:3:3: expected a number for the x of 'v', found \"x\"");
}

static void ignored_keywords_are_accepted(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("mtllib face.mtl\nusemtl skin\ns 1\ns off\n" TRIANGLE
                          "l 1 2\np 3\nf 1 2 3\nusemtl lips\n");
    assert_int_equal(fm_test_mesh_info(m).vertex_count, 3);
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 1);
    assert_int_equal(fm_test_mesh_info(m).group_count, 0);
    fm_mesh_destroy(m);
}

static void uvs_are_dropped_when_one_corner_has_no_vt(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "v 1 1 0\nf 1/1 2/2 3/3\nf 2 4 3\n");
    assert_null(fm_test_mesh_info(m).corner_uvs);
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 2);
    fm_mesh_destroy(m);
    m = parse_ok(TRIANGLE "f 1/1 2 3/3\n");
    assert_null(fm_test_mesh_info(m).corner_uvs);
    fm_mesh_destroy(m);
}

static void vertices_no_face_uses_are_kept(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(SIX "f 1 2 3\n");
    assert_int_equal(fm_test_mesh_info(m).vertex_count, 6);
    float p[18];
    get_positions(m, p);
    assert_float_exact(p[15], 2.0f);
    assert_float_exact(p[16], 1.0f);
    fm_mesh_destroy(m);
}

static void a_last_line_without_newline_is_read(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 0 1 0.5\nf 1 2 3");
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 1);
    fm_mesh_destroy(m);
    m = parse_ok("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nv 0 1 0.5");
    float p[12];
    get_positions(m, p);
    assert_float_exact(p[11], 0.5f);
    fm_mesh_destroy(m);
}

static void text_is_read_only_up_to_size_without_terminator(void **state)
{
    (void)state;
    /* The bytes after `size` would be an error if they were read. */
    const char *text = "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 2 3\nv 0 1 0.57\nf 4 2 3\nf 9 9 9\n";
    size_t cut = (size_t)(strstr(text, "0.57") - text) + 3; /* "...0.5" */
    fm_mesh *m = NULL;
    fm_error err;
    assert_int_equal(parse_bytes(text, cut, NULL, &m, &err), FM_OK);
    float p[12];
    get_positions(m, p);
    assert_float_exact(p[11], 0.5f);
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 1);
    fm_mesh_destroy(m);
    cut = (size_t)(strstr(text, "f 9") - text) - 1; /* up to "f 4 2 3" */
    assert_int_equal(parse_bytes(text, cut, NULL, &m, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 2);
    fm_mesh_destroy(m);
}

static void the_mesh_lives_in_the_given_allocator_and_scratch_is_freed(void **state)
{
    (void)state;
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_mesh *m = NULL;
    fm_error err;
    const char *text = TRIANGLE "g a b\nf 1/1 2/2 3/3\n";
    assert_int_equal(parse_bytes(text, strlen(text), &ta.hooks, &m, &err), FM_OK);
    assert_true(ta.calls > 1);
    assert_int_equal(ta.live_blocks, 1); /* the mesh is one block */
    fm_mesh_destroy(m);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
}

/* ---------------------------------------------------------------------------------------------
 * Malformed input: exact code, position and message */

static void a_bad_number_is_a_parse_error_at_its_column(void **state)
{
    (void)state;
    expect_error_str("v 0 0 0\nv 1 x 0\n", FM_ERR_PARSE, 2, 5,
                     "t.obj:2:5: expected a number for the y of 'v', found \"x\"");
    expect_error_str("v 0 0\n", FM_ERR_PARSE, 1, 6,
                     "t.obj:1:6: expected a number for the z of 'v', found end of line");
    expect_error_str("v 0 0", FM_ERR_PARSE, 1, 6,
                     "t.obj:1:6: expected a number for the z of 'v', found end of file");
    expect_error_str("v 0 0 # z\n", FM_ERR_PARSE, 1, 7,
                     "t.obj:1:7: expected a number for the z of 'v', found end of line");
    expect_error_str("vt 0.5 q\n", FM_ERR_PARSE, 1, 8,
                     "t.obj:1:8: expected a number for the v of 'vt', found \"q\"");
    expect_error_str("vn 1 2 3e\n", FM_ERR_PARSE, 1, 8,
                     "t.obj:1:8: expected a number for the z of 'vn', found \"3e\"");
    expect_error_str("v 1,5 0 0\n", FM_ERR_PARSE, 1, 3,
                     "t.obj:1:3: expected a number for the x of 'v', found \"1,5\"");
    expect_error_str("v 0 0 0 1 2\n", FM_ERR_PARSE, 1, 12,
                     "t.obj:1:12: expected a number for the blue of 'v', found end of line");
}

static void a_missing_index_is_a_parse_error_at_its_column(void **state)
{
    (void)state;
    expect_error_str(TRIANGLE "f 1 2 /3\n", FM_ERR_PARSE, 8, 7,
                     "t.obj:8:7: expected a vertex index for face corner 3, found \"/3\"");
    expect_error_str(TRIANGLE "f 1/ 2 3\n", FM_ERR_PARSE, 8, 5,
                     "t.obj:8:5: expected a texture coordinate index for face corner 1, found a "
                     "blank");
    expect_error_str(TRIANGLE "f 1 2 3//\n", FM_ERR_PARSE, 8, 10,
                     "t.obj:8:10: expected a normal index for face corner 3, found end of line");
    expect_error_str(TRIANGLE "f\n", FM_ERR_PARSE, 8, 2,
                     "t.obj:8:2: expected a vertex index after 'f', found end of line");
    expect_error_str(TRIANGLE "f 1/1/1/1 2 3\n", FM_ERR_PARSE, 8, 8,
                     "t.obj:8:8: expected a blank or end of line after face corner 1, found "
                     "\"/1\"");
    expect_error_str(TRIANGLE "f 1 2x 3\n", FM_ERR_PARSE, 8, 5,
                     "t.obj:8:5: expected a vertex index for face corner 2, found \"2x\"");
}

static void index_zero_is_out_of_range(void **state)
{
    (void)state;
    expect_error_str(TRIANGLE "f 0 1 2\n", FM_ERR_INDEX_RANGE, 8, 3,
                     "t.obj:8:3: face corner 1 refers to vertex 0, but OBJ indices start at 1");
    expect_error_str(TRIANGLE "f 1/0 2/1 3/1\n", FM_ERR_INDEX_RANGE, 8, 5,
                     "t.obj:8:5: face corner 1 refers to texture coordinate 0, but OBJ indices "
                     "start at 1");
}

static void an_index_beyond_the_vertices_so_far_is_out_of_range(void **state)
{
    (void)state;
    expect_error_str(SIX "v 3 0 0\nv 3 1 0\nf 1 2 9\n", FM_ERR_INDEX_RANGE, 9, 7,
                     "t.obj:9:7: face corner 3 refers to vertex 9, but only 8 vertices are "
                     "defined so far");
    /* A vertex defined after the face does not count. */
    expect_error_str("v 0 0 0\nv 1 0 0\nf 1 2 3\nv 0 1 0\n", FM_ERR_INDEX_RANGE, 3, 7,
                     "t.obj:3:7: face corner 3 refers to vertex 3, but only 2 vertices are "
                     "defined so far");
    expect_error_str("f 1 2 3\n", FM_ERR_INDEX_RANGE, 1, 3,
                     "t.obj:1:3: face corner 1 refers to vertex 1, but no vertices are defined "
                     "so far");
    expect_error_str(TRIANGLE "f -1 -2 -4\n", FM_ERR_INDEX_RANGE, 8, 9,
                     "t.obj:8:9: face corner 3 refers to vertex -4, but only 3 vertices are "
                     "defined so far");
    expect_error_str(TRIANGLE "f 1/1 2/2 3/5\n", FM_ERR_INDEX_RANGE, 8, 13,
                     "t.obj:8:13: face corner 3 refers to texture coordinate 5, but only 3 "
                     "texture coordinates are defined so far");
    expect_error_str(TRIANGLE "f 1//2 2//1 3//1\n", FM_ERR_INDEX_RANGE, 8, 6,
                     "t.obj:8:6: face corner 1 refers to normal 2, but only 1 normal is "
                     "defined so far");
    /* Digit runs beyond int64 are still indices, out of range, not a parse error. */
    expect_error_str(TRIANGLE "f 1 2 99999999999999999999\n", FM_ERR_INDEX_RANGE, 8, 7,
                     "t.obj:8:7: face corner 3 refers to vertex 99999999999999999999, but only "
                     "3 vertices are defined so far");
    expect_error_str(TRIANGLE "f 1 2 -9999999999999999999\n", FM_ERR_INDEX_RANGE, 8, 7,
                     "t.obj:8:7: face corner 3 refers to vertex -9999999999999999999, but only "
                     "3 vertices are defined so far");
}

static void a_face_with_fewer_than_three_distinct_vertices_is_degenerate(void **state)
{
    (void)state;
    expect_error_str(TRIANGLE "  f 1 2 1\n", FM_ERR_DEGENERATE, 8, 3,
                     "t.obj:8:3: expected a face with at least 3 distinct vertices, found 3 "
                     "corners naming 2");
    expect_error_str(TRIANGLE "f 1 2\n", FM_ERR_DEGENERATE, 8, 1,
                     "t.obj:8:1: expected a face with at least 3 distinct vertices, found 2 "
                     "corners naming 2");
    expect_error_str(TRIANGLE "f 2 -2 2/1 2//1\n", FM_ERR_DEGENERATE, 8, 1,
                     "t.obj:8:1: expected a face with at least 3 distinct vertices, found 4 "
                     "corners naming 1");
}

static void an_unknown_keyword_is_a_parse_error(void **state)
{
    (void)state;
    expect_error_str("v 0 0 0\nvx 1 2 3\n", FM_ERR_PARSE, 2, 1,
                     "t.obj:2:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"vx\"");
    expect_error_str("v 0 0 0\n  V 1 2 3\n", FM_ERR_PARSE, 2, 3,
                     "t.obj:2:3: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"V\"");
    expect_error_str("v 0 0 0\ncstype bezier\n", FM_ERR_PARSE, 2, 1,
                     "t.obj:2:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"cstype\"");
}

static void a_number_beyond_the_float_range_is_not_finite(void **state)
{
    (void)state;
    expect_error_str("v 0 0 1e999\n", FM_ERR_NOT_FINITE, 1, 7,
                     "t.obj:1:7: expected a number within the float range for the z of 'v', "
                     "found \"1e999\"");
    /* Just above FLT_MAX (3.40282347e38) after rounding. */
    expect_error_str("v 0 -3.5e38 0\n", FM_ERR_NOT_FINITE, 1, 5,
                     "t.obj:1:5: expected a number within the float range for the y of 'v', "
                     "found \"-3.5e38\"");
    expect_error_str(TRIANGLE "vt 1e39 0\n", FM_ERR_NOT_FINITE, 8, 4,
                     "t.obj:8:4: expected a number within the float range for the u of 'vt', "
                     "found \"1e39\"");
    /* Underflow is not an error: it reads as zero or a subnormal. */
    fm_mesh *m = parse_ok("v 1e-999 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
    float p[9];
    get_positions(m, p);
    assert_float_exact(p[0], 0.0f);
    fm_mesh_destroy(m);
}

static void nan_and_inf_text_are_not_finite(void **state)
{
    (void)state;
    expect_error_str("v nan 0 0\n", FM_ERR_NOT_FINITE, 1, 3,
                     "t.obj:1:3: expected a finite number for the x of 'v', found \"nan\"");
    expect_error_str("v 0 -INF 0\n", FM_ERR_NOT_FINITE, 1, 5,
                     "t.obj:1:5: expected a finite number for the y of 'v', found \"-INF\"");
    expect_error_str(
        "v 0 0 0 NaN(1)\n", FM_ERR_NOT_FINITE, 1, 9,
        "t.obj:1:9: expected a finite number for the w or red of 'v', found \"NaN(1)\"");
}

static void nul_bytes_are_reported_not_read_as_an_end(void **state)
{
    (void)state;
    /* A NUL byte means binary data, wherever it is; its position counts CRLF and a lone CR as
     * one line break each, as every other message does. */
    static const char text[] = "v 0 0 0\0\nv 1 0 0\n";
    expect_error(text, sizeof text - 1, FM_ERR_PARSE, 1, 8,
                 "t.obj:1:8: does not look like a Wavefront OBJ file: it has a NUL byte at 1:8");
    static const char name[] = "v 0 0 0\nv 1 0 0\nv 0 1 0\ng a\0b\nf 1 2 3\n";
    expect_error(name, sizeof name - 1, FM_ERR_PARSE, 4, 4,
                 "t.obj:4:4: does not look like a Wavefront OBJ file: it has a NUL byte at 4:4");
    static const char crlf[] = "v 0 0 0\r\nv 1\r\0";
    expect_error(crlf, sizeof crlf - 1, FM_ERR_PARSE, 3, 1,
                 "t.obj:3:1: does not look like a Wavefront OBJ file: it has a NUL byte at 3:1");
    static const char first[] = "\0v 0 0 0\n";
    expect_error(first, sizeof first - 1, FM_ERR_PARSE, 1, 1,
                 "t.obj:1:1: does not look like a Wavefront OBJ file: it has a NUL byte at 1:1");
}

static void text_that_is_not_obj_says_so_from_its_first_line(void **state)
{
    (void)state;
    /* A legacy VTK file: its first line is a comment to an OBJ reader, its title the first
     * line with data. */
    expect_error_str("# vtk DataFile Version 3.0\nvtk output\nASCII\nDATASET POLYDATA\n"
                     "POINTS 3 float\n0 0 0 1 0 0 0 1 0\n",
                     FM_ERR_PARSE, 2, 1,
                     "t.obj:2:1: does not look like a Wavefront OBJ file: first line starts with "
                     "'vtk'");
    expect_error_str("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nend_header\n",
                     FM_ERR_PARSE, 1, 1,
                     "t.obj:1:1: does not look like a Wavefront OBJ file: first line starts with "
                     "'ply'");
    expect_error_str("\n  \t# a comment\n\tsolid cube\nfacet normal 0 0 1\n", FM_ERR_PARSE, 3, 2,
                     "t.obj:3:2: does not look like a Wavefront OBJ file: first line starts with "
                     "'solid'");
    /* A binary file: an ELF header has NUL bytes; a PNG signature has none before its second
     * line, and starts with a byte that is not printable. */
    static const char elf[] = "\x7f"
                              "ELF\x02\x01\x01\0\0\0";
    expect_error(elf, sizeof elf - 1, FM_ERR_PARSE, 1, 8,
                 "t.obj:1:8: does not look like a Wavefront OBJ file: it has a NUL byte at 1:8");
    expect_error_str("\x89PNG\r\n\x1a\n", FM_ERR_PARSE, 1, 1,
                     "t.obj:1:1: does not look like a Wavefront OBJ file: first line starts with "
                     "the byte 0x89");
    /* Only the printable head of a word is quoted. */
    expect_error_str("abc\x01"
                     "def 1\n",
                     FM_ERR_PARSE, 1, 1,
                     "t.obj:1:1: does not look like a Wavefront OBJ file: first line starts with "
                     "'abc...'");
}

static void a_bad_line_in_an_obj_file_is_not_called_another_format(void **state)
{
    (void)state;
    /* After any OBJ statement, even one the reader ignores, a foreign word is a broken line. */
    expect_error_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nvtk 1\nf 1 2 3\n", FM_ERR_PARSE, 4, 1,
                     "t.obj:4:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"vtk\"");
    expect_error_str("mtllib face.mtl\nply\n", FM_ERR_PARSE, 2, 1,
                     "t.obj:2:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"ply\"");
    /* A file that starts with an OBJ statement this reader does not take is still OBJ. */
    expect_error_str("cstype bezier\nv 0 0 0\n", FM_ERR_PARSE, 1, 1,
                     "t.obj:1:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"cstype\"");
    expect_error_str("# free-form\nvp 0.5 0.5\n", FM_ERR_PARSE, 2, 1,
                     "t.obj:2:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or "
                     "p), found \"vp\"");
}

static void text_without_vertices_is_rejected(void **state)
{
    (void)state;
    expect_error_str("", FM_ERR_NO_VERTICES, 1, 1,
                     "t.obj:1:1: expected at least one 'v' line, found end of file");
    expect_error_str("# nothing\ng a\n", FM_ERR_NO_VERTICES, 3, 1,
                     "t.obj:3:1: expected at least one 'v' line, found end of file");
}

static void bad_arguments_are_rejected(void **state)
{
    (void)state;
    fm_mesh *m = NULL;
    fm_error err;
    assert_int_equal(fm_obj_parse("v 0 0 0", 7, NULL, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_obj_parse(NULL, 5, NULL, NULL, &m, &err), FM_ERR_INVALID_ARG);
    assert_null(m);
    assert_int_equal(fm_obj_parse(NULL, 0, NULL, NULL, &m, &err), FM_ERR_NO_VERTICES);
    assert_string_equal(err.message, "<memory>:1:1: expected at least one 'v' line, found end of "
                                     "file");
    fm_obj_read_desc desc;
    const uint32_t sizes[2] = {0, 3};
    for (size_t k = 0; k < COUNT_OF(sizes); k++) {
        fm_obj_read_desc_default(&desc);
        desc.struct_size = sizes[k];
        m = (fm_mesh *)(void *)&err;
        assert_int_equal(fm_obj_parse("v 0 0 0", 7, NULL, &desc, &m, &err), FM_ERR_INVALID_ARG);
        assert_null(m);
        assert_non_null(strstr(err.message, "fm_obj_parse: desc->struct_size is"));
        assert_int_equal(fm_obj_load(FM_TEST_DATA_DIR "/obj_cube_groups.obj", &desc, &m, &err),
                         FM_ERR_INVALID_ARG);
        assert_non_null(strstr(err.message, "fm_obj_load: desc->struct_size is"));
    }
    assert_int_equal(fm_obj_load(NULL, NULL, &m, &err), FM_ERR_INVALID_ARG);
    fm_obj_read_desc_default(NULL); /* no-op */
}

static void read_desc_may_be_null_truncated_or_larger_with_a_zero_tail(void **state)
{
    (void)state;
    const char *text = TRIANGLE "f 1 2 3\n";
    fm_mesh *m = NULL;
    fm_error err;
    /* NULL: malloc and free. */
    assert_int_equal(fm_obj_parse(text, strlen(text), NULL, NULL, &m, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(m).vertex_count, 3);
    fm_mesh_destroy(m);

    /* struct_size ending before the allocator: the garbage pointer there is never used. */
    fm_obj_read_desc desc;
    fm_obj_read_desc_default(&desc);
    desc.struct_size = (uint32_t)offsetof(fm_obj_read_desc, allocator);
    desc.allocator = (const fm_allocator *)(uintptr_t)0x10;
    assert_int_equal(fm_obj_parse(text, strlen(text), NULL, &desc, &m, &err), FM_OK);
    fm_mesh_destroy(m);
    assert_int_equal(fm_obj_load(FM_TEST_DATA_DIR "/obj_cube_groups.obj", &desc, &m, &err), FM_OK);
    fm_mesh_destroy(m);

    /* A descriptor from a newer header: accepted while the fields it adds are zero. */
    struct {
        fm_obj_read_desc known;
        uint64_t future;
    } newer;
    memset(&newer, 0, sizeof newer);
    fm_obj_read_desc_default(&newer.known);
    newer.known.struct_size = (uint32_t)sizeof newer;
    assert_int_equal(fm_obj_parse(text, strlen(text), NULL, &newer.known, &m, &err), FM_OK);
    fm_mesh_destroy(m);
    newer.future = 7;
    m = (fm_mesh *)(void *)&err;
    assert_int_equal(fm_obj_parse(text, strlen(text), NULL, &newer.known, &m, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(m);
    assert_non_null(strstr(err.message, "fm_obj_parse: desc sets byte"));
    assert_int_equal(fm_obj_load(FM_TEST_DATA_DIR "/obj_cube_groups.obj", &newer.known, &m, &err),
                     FM_ERR_INVALID_ARG);
    assert_null(m);
}

/* ---------------------------------------------------------------------------------------------
 * Long lines and mutated input */

static char *repeat(const char *head, char fill, size_t count, const char *tail, size_t *size)
{
    size_t h = strlen(head), t = strlen(tail);
    char *s = malloc(h + count + t);
    assert_non_null(s);
    memcpy(s, head, h);
    memset(s + h, fill, count);
    memcpy(s + h + count, tail, t);
    *size = h + count + t;
    return s;
}

static void megabyte_lines_are_survived(void **state)
{
    (void)state;
    const size_t mb = 1u << 20;
    size_t size;
    fm_mesh *m = NULL;
    fm_error err;

    char *s = repeat("#", 'x', mb, "\n" TRIANGLE "f 1 2 3\n", &size);
    assert_int_equal(parse_bytes(s, size, NULL, &m, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(m).polygon_count, 1);
    fm_mesh_destroy(m);
    free(s);

    /* A megabyte word: as the first line, text that is not OBJ; after a vertex, a bad line.
     * Either way the message quotes a short head of it. */
    s = repeat("", 'k', mb, " 1\n", &size);
    assert_int_equal(parse_bytes(s, size, NULL, &m, &err), FM_ERR_PARSE);
    assert_int_equal(err.line, 1);
    assert_int_equal(err.column, 1);
    assert_string_equal(err.message, "t.obj:1:1: does not look like a Wavefront OBJ file: first "
                                     "line starts with 'kkkkkkkkkkkkkkkkkkkkkkkk...'");
    free(s);
    s = repeat("v 0 0 0\n", 'k', mb, " 1\n", &size);
    assert_int_equal(parse_bytes(s, size, NULL, &m, &err), FM_ERR_PARSE);
    assert_int_equal(err.line, 2);
    assert_int_equal(err.column, 1);
    assert_non_null(strstr(err.message, "found \"kkkkkkkkkkkkkkkkkkkkkkkk...\""));
    free(s);

    s = repeat("v 0 0 ", '1', mb, "\n", &size);
    assert_int_equal(parse_bytes(s, size, NULL, &m, &err), FM_ERR_PARSE);
    assert_int_equal(err.column, 7);
    assert_non_null(strstr(err.message, "expected a number of at most 400 characters"));
    free(s);

    s = repeat(TRIANGLE "g ", 'n', mb, "\nf 1 2 3\n", &size);
    assert_int_equal(parse_bytes(s, size, NULL, &m, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(m).group_count, 1);
    assert_int_equal(strlen(fm_test_group_at(m, 0).name), mb);
    fm_mesh_destroy(m);
    free(s);

    s = repeat(TRIANGLE "f 1 2", ' ', mb, "3\n", &size);
    assert_int_equal(parse_bytes(s, size, NULL, &m, &err), FM_OK);
    fm_mesh_destroy(m);
    free(s);
}

static uint64_t next_random(uint64_t *s)
{
    /* xorshift64*: small, fixed, and the same on every platform. */
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return *s * 2685821657736338717ull;
}

static void mutated_text_never_crashes_and_every_failure_explains_itself(void **state)
{
    (void)state;
    static const char base[] =
        "# mutation base\nmtllib m.mtl\no face\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "v 0.5 0.5 1e-3 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\ng lips jaw\n"
        "f 1/1/1 2/2/1 3/3/1 4/4/1\ng\nf -5/-4 -4/-3 -1/-1\r\ns 1\nusemtl skin\n"
        "f 3//1 4//1 5//1 # end\nl 1 2\n";
    static const char alphabet[] = "0123456789 -+./#\n\r\tvtnfgoe\0";
    const size_t base_size = sizeof base - 1;
    char *buf = malloc(base_size + 256);
    assert_non_null(buf);
    uint64_t seed = 0x9e3779b97f4a7c15ull;
    int successes = 0, failures = 0;
    for (int iteration = 0; iteration < 4000; iteration++) {
        memcpy(buf, base, base_size);
        size_t size = base_size;
        int edits = 1 + (int)(next_random(&seed) % 4);
        for (int e = 0; e < edits; e++) {
            uint64_t r = next_random(&seed);
            size_t at = size ? (size_t)(r >> 8) % size : 0;
            switch (r % 6) {
            case 0: /* flip a bit */
                if (size)
                    buf[at] = (char)(buf[at] ^ (1 << ((r >> 40) % 8)));
                break;
            case 1: /* replace with a random byte */
                if (size)
                    buf[at] = (char)(r >> 48);
                break;
            case 2: /* replace with a byte that matters to the grammar */
                if (size)
                    buf[at] = alphabet[(r >> 48) % (sizeof alphabet - 1)];
                break;
            case 3: /* insert a byte */
                if (size < base_size + 200) {
                    memmove(buf + at + 1, buf + at, size - at);
                    buf[at] = alphabet[(r >> 48) % (sizeof alphabet - 1)];
                    size++;
                }
                break;
            case 4: /* truncate */ size = at; break;
            default: /* delete a byte */
                if (size) {
                    memmove(buf + at, buf + at + 1, size - at - 1);
                    size--;
                }
                break;
            }
        }
        fm_test_alloc ta;
        fm_test_alloc_init(&ta, 0);
        fm_mesh *m = NULL;
        fm_error err;
        fm_result r = parse_bytes(buf, size, &ta.hooks, &m, &err);
        if (r == FM_OK) {
            successes++;
            assert_non_null(m);
            /* Whatever was accepted must also survive a round trip unchanged. */
            fm_mesh *again = write_and_reparse(m);
            assert_same_geometry(m, again);
            fm_mesh_destroy(again);
            fm_mesh_destroy(m);
        } else {
            failures++;
            assert_true(r < 0);
            assert_null(m);
            assert_int_equal(err.code, r);
            assert_true(err.message[0] != '\0');
            assert_true(strlen(err.message) < sizeof err.message);
        }
        assert_int_equal(ta.live_blocks, 0);
    }
    free(buf);
    /* Both outcomes must have been exercised for the loop to mean anything. */
    assert_true(successes > 100);
    assert_true(failures > 100);
}

/* ---------------------------------------------------------------------------------------------
 * Allocation failures */

/* For every n until the call succeeds, failing the n-th allocation must give
 * FM_ERR_OUT_OF_MEMORY, no mesh and no live block. */
static void check_every_allocation_failure(const char *text, const char *path)
{
    long n;
    for (n = 1; n < 100000; n++) {
        fm_test_alloc ta;
        fm_test_alloc_init(&ta, n);
        fm_obj_read_desc desc;
        fm_obj_read_desc_default(&desc);
        desc.allocator = &ta.hooks;
        fm_mesh *m = (fm_mesh *)(void *)&ta; /* must be reset to NULL */
        fm_error err;
        fm_result r = path ? fm_obj_load(path, &desc, &m, &err)
                           : fm_obj_parse(text, strlen(text), "t.obj", &desc, &m, &err);
        if (r == FM_OK) {
            assert_true(ta.calls < n);
            fm_mesh_destroy(m);
            assert_int_equal(ta.live_blocks, 0);
            break;
        }
        assert_int_equal(r, FM_ERR_OUT_OF_MEMORY);
        assert_int_equal(err.code, FM_ERR_OUT_OF_MEMORY);
        assert_true(err.message[0] != '\0');
        assert_null(m);
        assert_int_equal(ta.live_blocks, 0);
        assert_int_equal(ta.live_bytes, 0);
    }
    /* The text needs many allocations (arrays, names, table, groups, mesh): all were tried. */
    assert_true(n > 10);
}

static void every_failed_allocation_in_parse_gives_out_of_memory_and_leaks_nothing(void **state)
{
    (void)state;
    check_every_allocation_failure("o face\n" SIX "vt 0 0\nvt 1 0\nvt 1 1\ng a b c\n"
                                   "f 1/1 2/2 3/3\ng d e f g h i j k l m n o p q r s t u v w x\n"
                                   "f 3/1 4/2 5/3 6/1\n",
                                   NULL);
}

static void every_failed_allocation_in_load_gives_out_of_memory_and_leaks_nothing(void **state)
{
    (void)state;
    check_every_allocation_failure(NULL, FM_TEST_DATA_DIR "/obj_cube_groups.obj");
}

/* ---------------------------------------------------------------------------------------------
 * Files */

static void load_reads_the_cube_from_test_data(void **state)
{
    (void)state;
    fm_mesh *m = NULL;
    fm_error err;
    fm_result r = fm_obj_load(FM_TEST_DATA_DIR "/obj_cube_groups.obj", NULL, &m, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    fm_mesh_info info = fm_test_mesh_info(m);
    assert_int_equal(info.vertex_count, 8);
    assert_int_equal(info.polygon_count, 6);
    for (uint32_t p = 0; p < 6; p++)
        assert_polygon(m, p, 4 * p, 4);
    assert_non_null(info.corner_uvs);
    const float first_face_uvs[8] = {0, 0, 1, 0, 1, 1, 0, 1};
    assert_floats_exact(info.corner_uvs, first_face_uvs, 8);
    assert_int_equal(info.group_count, 4);
    assert_string_equal(fm_test_group_at(m, 0).name, "cube");
    assert_string_equal(fm_test_group_at(m, 1).name, "bottom");
    assert_string_equal(fm_test_group_at(m, 2).name, "top");
    assert_string_equal(fm_test_group_at(m, 3).name, "sides");
    const uint32_t all[8] = {0, 1, 2, 3, 4, 5, 6, 7}, bottom[4] = {0, 1, 4, 5},
                   top[4] = {2, 3, 6, 7};
    assert_group(m, "cube", all, 8);
    assert_group(m, "bottom", bottom, 4);
    assert_group(m, "top", top, 4);
    assert_group(m, "sides", all, 8);
    for (int c = 0; c < 3; c++) {
        assert_float_exact(info.bounds_min[c], -1.0f);
        assert_float_exact(info.bounds_max[c], 1.0f);
    }
    fm_mesh_destroy(m);
}

static void load_of_a_missing_file_is_an_io_error(void **state)
{
    (void)state;
    fm_error err;
    fm_mesh *m = (fm_mesh *)(void *)&err; /* must be reset to NULL */
    const char *path = FM_TEST_DATA_DIR "/obj_no_such_file.obj";
    assert_int_equal(fm_obj_load(path, NULL, &m, &err), FM_ERR_IO);
    assert_null(m);
    assert_int_equal(err.code, FM_ERR_IO);
    assert_int_equal(strncmp(err.message, path, strlen(path)), 0);
}

static void parse_errors_in_a_file_name_its_path(void **state)
{
    (void)state;
    const char *path = FM_TEST_OUT_DIR "/obj_bad_keyword.obj";
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs("v 0 0 0\nbogus\n", f);
    assert_int_equal(fclose(f), 0);
    fm_mesh *m = NULL;
    fm_error err;
    assert_int_equal(fm_obj_load(path, NULL, &m, &err), FM_ERR_PARSE);
    char expected[1024];
    snprintf(expected, sizeof expected,
             "%s:2:1: expected a keyword (v, vt, vn, f, o, g, s, usemtl, mtllib, l or p), found "
             "\"bogus\"",
             path);
    assert_string_equal(err.message, expected);
    remove(path);
}

/* ---------------------------------------------------------------------------------------------
 * Writing */

static void round_trip_through_memory_is_bit_exact(void **state)
{
    (void)state;
    /* Values chosen to need all 9 digits, or to be awkward: -0, a subnormal, near FLT_MAX. */
    fm_mesh *m = parse_ok("v 0.1 -0 3.40282347e38\nv 1e-40 0.333333343 -123456.789\n"
                          "v 16777217 2.5 -1.17549435e-38\nv 7 8 9\nv 1 0.5 0.25\n"
                          "vt 0.1 0.2\nvt 0.7 0.9\nvt 1e-7 1\n"
                          "g lips\nf 1/1 2/2 3/3 4/1\nf 5/2 4/3 3/1\nf 1/3 2/1 5/2 4/2 3/3\n");
    fm_mesh *again = write_and_reparse(m);
    assert_same_geometry(m, again);
    fm_mesh_destroy(again);
    fm_mesh_destroy(m);

    /* A larger mesh without UVs, so the writer's buffer is flushed many times. */
    m = fm_test_grid(40, 0.1f);
    assert_non_null(m);
    membuf out = {NULL, 0, 0, 0, 0};
    assert_int_equal(fm_obj_write(m, NULL, 0, membuf_write, &out, NULL), FM_OK);
    assert_true(out.calls > 10);
    assert_int_equal(strncmp(out.data, "# ", 2), 0);
    assert_null(memchr(out.data, '\0', out.size));
    free(out.data);
    again = write_and_reparse(m);
    assert_same_geometry(m, again);
    fm_mesh_destroy(again);
    fm_mesh_destroy(m);
}

static void written_text_has_a_header_then_v_vt_and_f_lines(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok("v 0 0 0\nv 1 0 0\nv 0 1 0.5\nvt 0 0\nvt 1 0\nvt 0 1\n"
                          "f 1/1 2/2 3/3\nf 3/3 2/2 1/1\n");
    membuf out = {NULL, 0, 0, 0, 0};
    fm_error err;
    assert_int_equal(fm_obj_write(m, NULL, 0, membuf_write, &out, &err), FM_OK);
    const char *body = memchr(out.data, '\n', out.size);
    assert_non_null(body);
    assert_int_equal(out.data[0], '#');
    body++;
    const char *expected = "v 0 0 0\nv 1 0 0\nv 0 1 0.5\n"
                           "vt 0 0\nvt 1 0\nvt 0 1\nvt 0 1\nvt 1 0\nvt 0 0\n"
                           "f 1/1 2/2 3/3\nf 3/4 2/5 1/6\n";
    assert_int_equal((size_t)(out.data + out.size - body), strlen(expected));
    assert_memory_equal(body, expected, strlen(expected));
    free(out.data);
    fm_mesh_destroy(m);
}

static void write_uses_the_given_positions_and_stride(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    /* x, y, z and a padding float per vertex: a 16-byte stride. */
    float posed[12] = {5, 6, 7, -1, 0.5f, 0.25f, 0.125f, -1, -3, -2, -1, -1};
    membuf out = {NULL, 0, 0, 0, 0};
    assert_int_equal(fm_obj_write(m, posed, 16, membuf_write, &out, NULL), FM_OK);
    fm_mesh *again = NULL;
    fm_error err;
    assert_int_equal(parse_bytes(out.data, out.size, NULL, &again, &err), FM_OK);
    float p[9];
    get_positions(again, p);
    const float expected[9] = {5, 6, 7, 0.5f, 0.25f, 0.125f, -3, -2, -1};
    assert_memory_equal(p, expected, sizeof p);
    free(out.data);
    fm_mesh_destroy(again);
    fm_mesh_destroy(m);
}

static void write_rejects_a_non_finite_position_before_writing_anything(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    float posed[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    posed[8] = NAN;
    membuf out = {NULL, 0, 0, 0, 0};
    fm_error err;
    assert_int_equal(fm_obj_write(m, posed, 12, membuf_write, &out, &err), FM_ERR_NOT_FINITE);
    assert_int_equal(out.calls, 0);
    assert_string_equal(err.message, "fm_obj_write: vertex 2 has a non-finite coordinate z");
    posed[8] = 0;
    posed[3] = -INFINITY;
    assert_int_equal(fm_obj_write(m, posed, 12, membuf_write, &out, &err), FM_ERR_NOT_FINITE);
    assert_int_equal(out.calls, 0);

    const char *path = FM_TEST_OUT_DIR "/obj_not_written.obj";
    remove(path);
    assert_int_equal(fm_obj_save(m, posed, 12, path, &err), FM_ERR_NOT_FINITE);
    FILE *f = fopen(path, "rb");
    assert_null(f); /* not even created */
    fm_mesh_destroy(m);
}

static void write_rejects_bad_arguments(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    float posed[12] = {0};
    membuf out = {NULL, 0, 0, 0, 0};
    fm_error err;
    assert_int_equal(fm_obj_write(NULL, NULL, 0, membuf_write, &out, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_obj_write(m, NULL, 0, NULL, &out, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_obj_write(m, posed, 8, membuf_write, &out, &err), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_obj_write(m, posed, 14, membuf_write, &out, &err), FM_ERR_BAD_STRIDE);
    assert_int_equal(fm_obj_save(m, NULL, 0, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_obj_save(NULL, NULL, 0, FM_TEST_OUT_DIR "/obj_x.obj", &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(out.calls, 0);
    fm_mesh_destroy(m);
}

static void write_and_save_reject_misaligned_positions_writing_nothing(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    unsigned char *block = calloc(1, 9 * sizeof(float) + 2);
    assert_non_null(block);
    const float *odd = (const float *)(const void *)(block + 2);
    membuf out = {NULL, 0, 0, 0, 0};
    fm_error err;
    assert_int_equal(fm_obj_write(m, odd, 12, membuf_write, &out, &err), FM_ERR_MISALIGNED);
    assert_int_equal(err.code, FM_ERR_MISALIGNED);
    assert_non_null(strstr(err.message, "fm_obj_write: positions must be 4-byte aligned"));
    assert_int_equal(out.calls, 0);
    /* The stride is checked first. */
    assert_int_equal(fm_obj_write(m, odd, 10, membuf_write, &out, &err), FM_ERR_BAD_STRIDE);

    const char *path = FM_TEST_OUT_DIR "/obj_misaligned.obj";
    remove(path);
    assert_int_equal(fm_obj_save(m, odd, 12, path, &err), FM_ERR_MISALIGNED);
    assert_non_null(strstr(err.message, "fm_obj_save: positions must be 4-byte aligned"));
    FILE *f = fopen(path, "rb");
    assert_null(f); /* not even created */
    free(block);
    fm_mesh_destroy(m);
}

static void a_failing_sink_stops_the_writer_with_an_io_error(void **state)
{
    (void)state;
    fm_mesh *m = fm_test_grid(30, 1.0f);
    assert_non_null(m);
    for (int fail_at = 1; fail_at <= 3; fail_at++) {
        membuf out = {NULL, 0, 0, 0, fail_at};
        fm_error err;
        assert_int_equal(fm_obj_write(m, NULL, 0, membuf_write, &out, &err), FM_ERR_IO);
        assert_int_equal(err.code, FM_ERR_IO);
        /* The writer stops at the first refusal. */
        assert_int_equal(out.calls, fail_at);
        free(out.data);
    }
    fm_mesh_destroy(m);
}

static void save_to_an_unwritable_path_is_an_io_error_naming_it(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    const char *path = FM_TEST_OUT_DIR "/obj_no_such_dir/x.obj";
    fm_error err;
    assert_int_equal(fm_obj_save(m, NULL, 0, path, &err), FM_ERR_IO);
    char expected[1024];
    snprintf(expected, sizeof expected, "%s: cannot open for writing: %s", path, strerror(ENOENT));
    assert_string_equal(err.message, expected);
    fm_mesh_destroy(m);
}

static void save_keeps_the_old_file_until_the_new_one_is_complete(void **state)
{
    (void)state;
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    const char *path = FM_TEST_OUT_DIR "/obj_replaced.obj";
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fputs("old\n", f);
    fclose(f);
    /* A failed save (a non-finite position) leaves the old file exactly as it was. */
    float bad[9] = {0, 0, 0, 1, 0, 0, 0, NAN, 0};
    fm_error err;
    assert_int_equal(fm_obj_save(m, bad, 12, path, &err), FM_ERR_NOT_FINITE);
    char buf[16] = {0};
    f = fopen(path, "rb");
    assert_non_null(f);
    assert_int_equal(fread(buf, 1, sizeof buf - 1, f), 4);
    fclose(f);
    assert_string_equal(buf, "old\n");
    /* A good save replaces it whole. */
    assert_int_equal(fm_obj_save(m, NULL, 0, path, &err), FM_OK);
    fm_mesh *back = NULL;
    assert_int_equal(fm_obj_load(path, NULL, &back, &err), FM_OK);
    assert_same_geometry(m, back);
    fm_mesh_destroy(back);
    fm_mesh_destroy(m);
}

static void save_to_a_full_device_is_an_io_error(void **state)
{
    (void)state;
    /* /dev/full takes the open and fails every write; it is written in place, not replaced. */
    FILE *probe = fopen("/dev/full", "wb");
    if (!probe) {
        print_message("skipped: no /dev/full on this system\n");
        skip();
    }
    fclose(probe);
    fm_mesh *m = parse_ok(TRIANGLE "f 1 2 3\n");
    fm_error err;
    assert_int_equal(fm_obj_save(m, NULL, 0, "/dev/full", &err), FM_ERR_IO);
    assert_non_null(strstr(err.message, "/dev/full: write failed"));
    fm_mesh_destroy(m);
}

static void save_then_load_round_trips_the_cube(void **state)
{
    (void)state;
    fm_mesh *m = NULL;
    assert_int_equal(fm_obj_load(FM_TEST_DATA_DIR "/obj_cube_groups.obj", NULL, &m, NULL), FM_OK);
    const char *path = FM_TEST_OUT_DIR "/obj_cube_round_trip.obj";
    fm_error err;
    assert_int_equal(fm_obj_save(m, NULL, 0, path, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    fm_mesh *again = NULL;
    assert_int_equal(fm_obj_load(path, NULL, &again, &err), FM_OK);
    assert_same_geometry(m, again);
    assert_int_equal(fm_test_mesh_info(again).group_count, 0); /* groups are not written */
    fm_mesh_destroy(again);
    fm_mesh_destroy(m);
    remove(path);
}

/* ---------------------------------------------------------------------------------------------
 * The MediaPipe canonical face */

static void mediapipe_face_loads_as_468_vertices_and_898_triangles(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *m = NULL;
    fm_error err;
    fm_result r =
        fm_obj_load(fm_test_facedata(0, "mediapipe/canonical_face_model.obj"), NULL, &m, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    fm_mesh_info info = fm_test_mesh_info(m);
    assert_int_equal(info.vertex_count, 468);
    assert_int_equal(info.polygon_count, 898);
    for (uint32_t p = 0; p < 898; p++)
        assert_polygon(m, p, 3 * p, 3);
    assert_non_null(info.corner_uvs);
    float *pos = malloc(12 * 468);
    assert_non_null(pos);
    get_positions(m, pos);
    /* The file's first line: "v 0.000000 -3.406404 5.979507". */
    assert_float_exact(pos[0], 0.0f);
    assert_float_exact(pos[1], -3.406404f);
    assert_float_exact(pos[2], 5.979507f);
    free(pos);
    /* Its first face, "f 174/43 156/119 134/220": 1-based in the file, 0-based in the mesh. */
    const uint32_t *idx = info.indices;
    assert_int_equal(idx[0], 173);
    assert_int_equal(idx[1], 155);
    assert_int_equal(idx[2], 133);
    fm_mesh_destroy(m);
}

static void mediapipe_face_save_and_load_is_bit_exact(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *m = NULL;
    assert_int_equal(
        fm_obj_load(fm_test_facedata(0, "mediapipe/canonical_face_model.obj"), NULL, &m, NULL),
        FM_OK);
    const char *path = FM_TEST_OUT_DIR "/obj_mediapipe_round_trip.obj";
    fm_error err;
    assert_int_equal(fm_obj_save(m, NULL, 0, path, &err), FM_OK);
    fm_mesh *again = NULL;
    fm_result r = fm_obj_load(path, NULL, &again, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_same_geometry(m, again);
    fm_mesh_destroy(again);
    fm_mesh_destroy(m);
    remove(path);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(positions_are_read_exactly_and_w_is_ignored),
        cmocka_unit_test(vertex_colours_after_xyz_are_accepted_and_dropped),
        cmocka_unit_test(vt_with_only_u_takes_v_as_zero),
        cmocka_unit_test(corner_form_v_gives_indices_and_no_uvs),
        cmocka_unit_test(corner_form_v_vt_keeps_one_uv_per_corner),
        cmocka_unit_test(corner_form_v_vn_ignores_normals),
        cmocka_unit_test(corner_form_v_vt_vn_keeps_uvs_and_ignores_normals),
        cmocka_unit_test(negative_indices_count_back_from_the_last_defined),
        cmocka_unit_test(quads_and_ngons_keep_their_polygon_sizes),
        cmocka_unit_test(g_groups_hold_the_sorted_vertices_of_the_faces_after_them),
        cmocka_unit_test(g_with_several_names_adds_each_vertex_to_every_group),
        cmocka_unit_test(a_group_name_seen_again_merges_into_the_same_group),
        cmocka_unit_test(groups_without_vertices_are_dropped),
        cmocka_unit_test(o_names_a_group_that_spans_the_g_groups_inside_it),
        cmocka_unit_test(o_starts_without_the_previous_g_groups),
        cmocka_unit_test(comments_blank_lines_and_crlf_are_skipped),
        cmocka_unit_test(ignored_keywords_are_accepted),
        cmocka_unit_test(uvs_are_dropped_when_one_corner_has_no_vt),
        cmocka_unit_test(vertices_no_face_uses_are_kept),
        cmocka_unit_test(a_last_line_without_newline_is_read),
        cmocka_unit_test(text_is_read_only_up_to_size_without_terminator),
        cmocka_unit_test(the_mesh_lives_in_the_given_allocator_and_scratch_is_freed),
        cmocka_unit_test(a_bad_number_is_a_parse_error_at_its_column),
        cmocka_unit_test(a_missing_index_is_a_parse_error_at_its_column),
        cmocka_unit_test(index_zero_is_out_of_range),
        cmocka_unit_test(an_index_beyond_the_vertices_so_far_is_out_of_range),
        cmocka_unit_test(a_face_with_fewer_than_three_distinct_vertices_is_degenerate),
        cmocka_unit_test(an_unknown_keyword_is_a_parse_error),
        cmocka_unit_test(a_number_beyond_the_float_range_is_not_finite),
        cmocka_unit_test(nan_and_inf_text_are_not_finite),
        cmocka_unit_test(nul_bytes_are_reported_not_read_as_an_end),
        cmocka_unit_test(text_that_is_not_obj_says_so_from_its_first_line),
        cmocka_unit_test(a_bad_line_in_an_obj_file_is_not_called_another_format),
        cmocka_unit_test(text_without_vertices_is_rejected),
        cmocka_unit_test(bad_arguments_are_rejected),
        cmocka_unit_test(read_desc_may_be_null_truncated_or_larger_with_a_zero_tail),
        cmocka_unit_test(megabyte_lines_are_survived),
        cmocka_unit_test(mutated_text_never_crashes_and_every_failure_explains_itself),
        cmocka_unit_test(every_failed_allocation_in_parse_gives_out_of_memory_and_leaks_nothing),
        cmocka_unit_test(every_failed_allocation_in_load_gives_out_of_memory_and_leaks_nothing),
        cmocka_unit_test(load_reads_the_cube_from_test_data),
        cmocka_unit_test(load_of_a_missing_file_is_an_io_error),
        cmocka_unit_test(parse_errors_in_a_file_name_its_path),
        cmocka_unit_test(round_trip_through_memory_is_bit_exact),
        cmocka_unit_test(written_text_has_a_header_then_v_vt_and_f_lines),
        cmocka_unit_test(write_uses_the_given_positions_and_stride),
        cmocka_unit_test(write_rejects_a_non_finite_position_before_writing_anything),
        cmocka_unit_test(write_rejects_bad_arguments),
        cmocka_unit_test(write_and_save_reject_misaligned_positions_writing_nothing),
        cmocka_unit_test(a_failing_sink_stops_the_writer_with_an_io_error),
        cmocka_unit_test(save_to_an_unwritable_path_is_an_io_error_naming_it),
        cmocka_unit_test(save_keeps_the_old_file_until_the_new_one_is_complete),
        cmocka_unit_test(save_to_a_full_device_is_an_io_error),
        cmocka_unit_test(save_then_load_round_trips_the_cube),
        cmocka_unit_test(mediapipe_face_loads_as_468_vertices_and_898_triangles),
        cmocka_unit_test(mediapipe_face_save_and_load_is_bit_exact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
