/* Tests of lib/mesh/known_landmarks.c, landmark_file.c and prepare.c: landmark tables, landmarks
 * files and opening a mesh's closed mouth and eyes. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* ---------------------------------------------------------------------------------------------
 * Helpers */

static uint32_t table_vertex(const fm_landmark_desc *t, uint32_t n, const char *name)
{
    for (uint32_t k = 0; k < n; k++)
        if (strcmp(t[k].name, name) == 0)
            return t[k].vertex;
    fail_msg("no landmark '%s' in the table", name);
    return UINT32_MAX;
}

static int in_list(uint32_t v, const uint32_t *list, size_t n)
{
    for (size_t k = 0; k < n; k++)
        if (list[k] == v)
            return 1;
    return 0;
}

/* The inner lip and lid contours of MediaPipe (its FACEMESH_LIPS and _EYE edge lists, read off
 * regions.json): each from one corner through the upper (resp. lower) mid to the other. */
static const uint32_t LIP_UPPER[] = {78, 191, 80, 81, 82, 13, 312, 311, 310, 415, 308};
static const uint32_t LIP_LOWER[] = {78, 95, 88, 178, 87, 14, 317, 402, 318, 324, 308};
static const uint32_t LID_UPPER_L[] = {362, 398, 384, 385, 386, 387, 388, 466, 263};
static const uint32_t LID_LOWER_L[] = {362, 382, 381, 380, 374, 373, 390, 249, 263};
static const uint32_t LID_UPPER_R[] = {133, 173, 157, 158, 159, 160, 161, 246, 33};
static const uint32_t LID_LOWER_R[] = {133, 155, 154, 153, 145, 144, 163, 7, 33};

typedef struct contour {
    const uint32_t *upper, *lower;
    size_t n_upper, n_lower;
} contour;

static const contour CONTOURS[3] = {
    {LIP_UPPER, LIP_LOWER, COUNT_OF(LIP_UPPER), COUNT_OF(LIP_LOWER)},
    {LID_UPPER_L, LID_LOWER_L, COUNT_OF(LID_UPPER_L), COUNT_OF(LID_LOWER_L)},
    {LID_UPPER_R, LID_LOWER_R, COUNT_OF(LID_UPPER_R), COUNT_OF(LID_LOWER_R)}};

/* 1 when polygon p (corners c[0..n)) lies on the contour and joins its upper side (a vertex
 * only on the upper margin) to its lower side: the polygons that close the slit. */
static int bridges(const contour *k, const uint32_t *c, uint32_t n)
{
    int up = 0, low = 0;
    for (uint32_t i = 0; i < n; i++) {
        int u = in_list(c[i], k->upper, k->n_upper), l = in_list(c[i], k->lower, k->n_lower);
        if (!u && !l)
            return 0;
        up |= u && !l;
        low |= l && !u;
    }
    return up && low;
}

/* Checks that out is mesh without exactly the polygons that bridge a contour, in order, with
 * their UVs, and the same vertices; returns how many bridged each contour. */
static void check_removed_bridges(const fm_mesh *mesh, const fm_mesh *out, uint32_t removed[3])
{
    fm_mesh_info a = fm_test_mesh_info(mesh), b = fm_test_mesh_info(out);
    assert_int_equal(a.vertex_count, b.vertex_count);
    float *pa = fm_test_positions(mesh), *pb = fm_test_positions(out);
    assert_memory_equal(pa, pb, (size_t)a.vertex_count * 3 * sizeof(float));
    free(pa);
    free(pb);
    assert_int_equal(a.corner_uvs != NULL, b.corner_uvs != NULL);
    uint32_t kept = 0;
    removed[0] = removed[1] = removed[2] = 0;
    for (uint32_t p = 0; p < a.polygon_count; p++) {
        const uint32_t *c = a.indices + a.polygon_first[p];
        uint32_t n = a.polygon_first[p + 1] - a.polygon_first[p];
        int gone = 0;
        for (int k = 0; k < 3; k++)
            if (bridges(&CONTOURS[k], c, n)) {
                removed[k]++;
                gone = 1;
            }
        if (gone)
            continue;
        assert_true(kept < b.polygon_count);
        uint32_t first = b.polygon_first[kept];
        assert_int_equal(b.polygon_first[kept + 1] - first, n);
        assert_memory_equal(b.indices + first, c, n * sizeof *c);
        if (a.corner_uvs)
            assert_memory_equal(b.corner_uvs + 2 * first, a.corner_uvs + 2 * a.polygon_first[p],
                                2 * n * sizeof(float));
        kept++;
    }
    assert_int_equal(kept, b.polygon_count);
}

/* 1 when some polygon of the mesh has both vertices. */
static int joined(const fm_mesh *mesh, uint32_t v, uint32_t w)
{
    fm_mesh_info mi = fm_test_mesh_info(mesh);
    for (uint32_t p = 0; p < mi.polygon_count; p++) {
        const uint32_t *c = mi.indices + mi.polygon_first[p];
        uint32_t n = mi.polygon_first[p + 1] - mi.polygon_first[p];
        if (in_list(v, c, n) && in_list(w, c, n))
            return 1;
    }
    return 0;
}

static const char *write_file(const char *name, const char *text)
{
    static char path[4][512];
    static int slot;
    char *p = path[slot++ % 4];
    snprintf(p, sizeof path[0], "%s/%s", FM_TEST_OUT_DIR, name);
    FILE *f = fopen(p, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, strlen(text), f), strlen(text));
    assert_int_equal(fclose(f), 0);
    return p;
}

/* Prepares the built-in face (detail 1) with a landmarks file and extra landmarks. */
static fm_result prepare_with_file(const char *path, const fm_landmark_desc *extra, uint32_t n,
                                   fm_mesh **out, fm_error *err)
{
    fm_mesh *face = fm_test_builtin_face(1);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.landmarks_path = path;
    d.landmarks = extra;
    d.landmark_count = n;
    *out = (fm_mesh *)(void *)err; /* must be reset */
    fm_result r = fm_mesh_prepare(face, &d, out, NULL, err);
    fm_mesh_destroy(face);
    return r;
}

static void expect_file_error(const char *name, const char *text, fm_result code, uint32_t line,
                              uint32_t column, const char *message_tail)
{
    const char *path = write_file(name, text);
    fm_mesh *out;
    fm_error err;
    assert_int_equal(prepare_with_file(path, NULL, 0, &out, &err), code);
    assert_null(out);
    assert_int_equal(err.code, code);
    char want[1024];
    snprintf(want, sizeof want, "fm_mesh_prepare: %s:%u:%u: %s", path, (unsigned)line,
             (unsigned)column, message_tail);
    assert_string_equal(err.message, want);
}

/* ---------------------------------------------------------------------------------------------
 * Known landmarks */

static void mediapipe_tables_have_the_designed_ids(void **state)
{
    (void)state;
    const fm_landmark_desc *t;
    uint32_t n;
    assert_int_equal(fm_known_landmarks("mediapipe", 468, &t, &n), FM_OK);
    assert_int_equal(n, 20);
    assert_int_equal(table_vertex(t, n, "mouth_corner_l"), 291);
    assert_int_equal(table_vertex(t, n, "mouth_corner_r"), 61);
    assert_int_equal(table_vertex(t, n, "lip_upper_mid"), 13);
    assert_int_equal(table_vertex(t, n, "lip_lower_mid"), 14);
    assert_int_equal(table_vertex(t, n, "eyelid_upper_mid_l"), 386);
    assert_int_equal(table_vertex(t, n, "eyelid_lower_mid_r"), 145);
    assert_int_equal(table_vertex(t, n, "forehead"), 10);
    for (uint32_t k = 0; k < n; k++)
        assert_below(t[k].vertex, 468);
    const fm_landmark_desc *t2;
    uint32_t n2;
    assert_int_equal(fm_known_landmarks("mediapipe", 478, &t2, &n2), FM_OK);
    assert_int_equal(n2, 22);
    for (uint32_t k = 0; k < n; k++) /* the same face points, plus the pupils */
        assert_int_equal(table_vertex(t2, n2, t[k].name), t[k].vertex);
    assert_int_equal(table_vertex(t2, n2, "eye_centre_l"), 473);
    assert_int_equal(table_vertex(t2, n2, "eye_centre_r"), 468);
    /* Names are unique within each table. */
    for (uint32_t i = 0; i < n2; i++)
        for (uint32_t j = i + 1; j < n2; j++)
            assert_true(strcmp(t2[i].name, t2[j].name) != 0);
}

static void known_landmarks_refuse_unknown_topologies(void **state)
{
    (void)state;
    const fm_landmark_desc *t = (const fm_landmark_desc *)(const void *)state;
    uint32_t n = 7;
    assert_int_equal(fm_known_landmarks("mediapipe", 470, &t, &n), FM_ERR_NOT_FOUND);
    assert_null(t);
    assert_int_equal(n, 0);
    assert_int_equal(fm_known_landmarks("MediaPipe", 468, &t, &n), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_known_landmarks("flame", 5023, &t, &n), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_known_landmarks(NULL, 468, &t, &n), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_known_landmarks("mediapipe", 468, NULL, &n), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_known_landmarks("mediapipe", 468, &t, NULL), FM_ERR_INVALID_ARG);
    assert_null(t);
}

/* The ids are where the names say on the canonical mesh: +x is the subject's left, sided
 * points mirror each other, midline points are on x = 0, upper above lower. */
static void mediapipe_ids_sit_where_their_names_say(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = fm_test_mediapipe(1);
    float *p = fm_test_positions(mesh);
    const fm_landmark_desc *t;
    uint32_t n;
    assert_int_equal(fm_known_landmarks("mediapipe", 478, &t, &n), FM_OK);
    for (uint32_t k = 0; k < n; k++) {
        const char *name = t[k].name;
        size_t len = strlen(name);
        const float *x = p + 3 * t[k].vertex;
        if (len > 2 && strcmp(name + len - 2, "_l") == 0) {
            char other[64];
            snprintf(other, sizeof other, "%.*s_r", (int)(len - 2), name);
            const float *y = p + 3 * table_vertex(t, n, other);
            assert_above(x[0], 0.5); /* cm: well off the midline */
            assert_near(y[0], -x[0], 1e-5);
            assert_near(y[1], x[1], 1e-5);
            assert_near(y[2], x[2], 1e-5);
        } else if (len <= 2 || strcmp(name + len - 2, "_r") != 0) {
            assert_near(x[0], 0.0, 1e-6);
        }
    }
    const float *up = p + 3 * table_vertex(t, n, "lip_upper_mid");
    const float *low = p + 3 * table_vertex(t, n, "lip_lower_mid");
    assert_above(up[1], low[1]);
    assert_above(p[3 * 386 + 1], p[3 * 374 + 1]);
    assert_above(p[3 * 10 + 1], p[3 * 168 + 1]); /* forehead above the bridge */
    assert_above(p[3 * 168 + 1], p[3 * 1 + 1]);  /* bridge above the nose tip */
    assert_above(p[3 * 1 + 1], p[3 * 152 + 1]);  /* nose tip above the chin */
    assert_above(p[3 * 1 + 2], p[3 * 168 + 2]);  /* the nose tip is the most forward */
    assert_above(p[3 * 263], p[3 * 362]);        /* outer corner further out than inner */
    free(p);
    fm_mesh_destroy(mesh);
}

/* ---------------------------------------------------------------------------------------------
 * Landmarks files */

static void landmarks_file_adds_and_replaces_by_name(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(1);
    uint32_t chin = fm_test_landmark(face, "chin");
    uint32_t nose = fm_test_landmark(face, "nose_tip");
    fm_mesh_info fi = fm_test_mesh_info(face);
    fm_mesh_destroy(face);
    const char *path = write_file("landmarks_good.json",
                                  "{\"version\": 3, \"x-tool\": {\"a\": [1, 2.5, null, true]},\n"
                                  " \"landmarks\": {\"chin\": 7, \"my_point\": 12,\n"
                                  "   \"nose_tip\": 3},\n"
                                  " \"notes\": \"ignored\"}\n");
    assert_true(chin != 7 && nose != 3);
    fm_landmark_desc extra[] = {{"nose_tip", 4}, {"another", 5}};
    fm_mesh *out;
    fm_error err;
    assert_int_equal(prepare_with_file(path, extra, 2, &out, &err), FM_OK);
    assert_non_null(out);
    assert_int_equal(fm_test_landmark(out, "chin"), 7);      /* the file replaced the mesh's */
    assert_int_equal(fm_test_landmark(out, "my_point"), 12); /* the file added */
    assert_int_equal(fm_test_landmark(out, "nose_tip"), 4);  /* the caller replaced the file's */
    assert_int_equal(fm_test_landmark(out, "another"), 5);
    assert_int_equal(fm_test_mesh_info(out).landmark_count, fi.landmark_count + 2);
    fm_mesh_destroy(out);
    /* An empty landmarks object changes nothing. */
    path = write_file("landmarks_empty.json", "{\"landmarks\": {}}");
    assert_int_equal(prepare_with_file(path, NULL, 0, &out, &err), FM_OK);
    assert_int_equal(fm_test_landmark(out, "chin"), chin);
    fm_mesh_destroy(out);
}

static void landmarks_file_errors_name_the_position(void **state)
{
    (void)state;
    expect_file_error("lm_syntax.json", "{\"landmarks\": {\"chin\" 3}}", FM_ERR_PARSE, 1, 23,
                      "expected ':' after a landmark name, found '3'");
    fm_mesh *face = fm_test_builtin_face(1);
    char want[128];
    snprintf(want, sizeof want, "landmark 'chin' is vertex 99999, but the mesh has %u vertices",
             (unsigned)fm_test_mesh_info(face).vertex_count);
    fm_mesh_destroy(face);
    expect_file_error("lm_range.json", "{\"landmarks\": {\n  \"chin\": 99999}}", FM_ERR_INDEX_RANGE,
                      2, 11, want);
    expect_file_error("lm_dup.json", "{\"landmarks\": {\"chin\": 1,\n \"chin\": 2}}",
                      FM_ERR_DUPLICATE_NAME, 2, 2, "landmark 'chin' is given twice");
    expect_file_error("lm_float.json", "{\"landmarks\": {\"chin\": 1.5}}", FM_ERR_PARSE, 1, 24,
                      "expected a vertex index (an integer >= 0), found '1'");
    expect_file_error("lm_neg.json", "{\"landmarks\": {\"chin\": -1}}", FM_ERR_PARSE, 1, 24,
                      "expected a vertex index (an integer >= 0), found '-'");
    expect_file_error("lm_str.json", "{\"landmarks\": {\"chin\": \"1\"}}", FM_ERR_PARSE, 1, 24,
                      "expected a vertex index (an integer >= 0), found '\"'");
    expect_file_error("lm_empty_name.json", "{\"landmarks\": {\"\": 1}}", FM_ERR_PARSE, 1, 16,
                      "landmark name is empty");
    expect_file_error("lm_utf8.json", "{\"landmarks\": {\"a\xff\": 1}}", FM_ERR_PARSE, 1, 18,
                      "expected UTF-8 text, found byte 0xff");
    expect_file_error("lm_long.json",
                      "{\"landmarks\": "
                      "{\"aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\": 1}}",
                      FM_ERR_PARSE, 1, 16, "landmark name is longer than 63 bytes");
    expect_file_error("lm_none.json", "{\"marks\": {}}", FM_ERR_PARSE, 1, 1,
                      "expected a \"landmarks\" member in the object");
    expect_file_error("lm_twice.json", "{\"landmarks\": {}, \"landmarks\": {}}", FM_ERR_PARSE, 1,
                      19, "\"landmarks\" is given twice");
    expect_file_error("lm_array.json", "[1]", FM_ERR_PARSE, 1, 1,
                      "expected a JSON object ('{'), found '['");
    expect_file_error("lm_trailing.json", "{\"landmarks\": {}} x", FM_ERR_PARSE, 1, 19,
                      "expected the end of the file, found 'x'");
    expect_file_error("lm_open.json", "{\"landmarks\": {\"chin\": 1", FM_ERR_PARSE, 1, 25,
                      "expected ',' or '}' after a landmark, found end of file");
}

static void landmarks_file_missing_is_an_io_error_naming_it(void **state)
{
    (void)state;
    const char *path = FM_TEST_OUT_DIR "/no_such_dir/landmarks.json";
    fm_mesh *out;
    fm_error err;
    assert_int_equal(prepare_with_file(path, NULL, 0, &out, &err), FM_ERR_IO);
    assert_null(out);
    assert_int_equal(err.code, FM_ERR_IO);
    assert_non_null(strstr(err.message, path));
}

static void caller_landmarks_are_checked(void **state)
{
    (void)state;
    fm_mesh *out;
    fm_error err;
    fm_mesh *face = fm_test_builtin_face(1);
    uint32_t n = fm_test_mesh_info(face).vertex_count;
    fm_mesh_destroy(face);
    fm_landmark_desc range[] = {{"chin", n}};
    assert_int_equal(prepare_with_file(NULL, range, 1, &out, &err), FM_ERR_INDEX_RANGE);
    assert_null(out);
    char want[160];
    snprintf(want, sizeof want,
             "fm_mesh_prepare: landmarks[0] 'chin' is vertex %u, but the mesh has %u vertices",
             (unsigned)n, (unsigned)n);
    assert_string_equal(err.message, want);
    fm_landmark_desc twice[] = {{"a", 1}, {"a", 2}};
    assert_int_equal(prepare_with_file(NULL, twice, 2, &out, &err), FM_ERR_DUPLICATE_NAME);
    assert_null(out);
    fm_landmark_desc unnamed[] = {{NULL, 1}};
    assert_int_equal(prepare_with_file(NULL, unnamed, 1, &out, &err), FM_ERR_INVALID_ARG);
    fm_landmark_desc empty[] = {{"", 1}};
    assert_int_equal(prepare_with_file(NULL, empty, 1, &out, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(prepare_with_file(NULL, NULL, 1, &out, &err), FM_ERR_INVALID_ARG);
    assert_null(out);
}

/* ---------------------------------------------------------------------------------------------
 * Preparation */

/* A hand-made mouth: a slit from (-1, 0) to (1, 0) in z = 0 closed by two triangles and two
 * quads between the rows y = +-0.1, a row of lip quads above and below, and eye corners. The
 * walk must take exactly the four closing polygons. */
static fm_mesh *hand_mouth(float scale, int bag, fm_mesh_prepare_info *info, fm_result *result)
{
    static const float xyz[] = {
        -1,    0,      0,     -0.5f, 0.1f,  0,    0,    0.1f,  0, 0.5f, 0.1f, 0, 1, 0, 0, /* 0-4 */
        -0.5f, -0.1f,  0,     0,     -0.1f, 0,    0.5f, -0.1f, 0,                         /* 5-7 */
        -0.5f, 0.5f,   0,     0,     0.5f,  0,    0.5f, 0.5f,  0,                         /* 8-10 */
        -0.5f, -0.5f,  0,     0,     -0.5f, 0,    0.5f, -0.5f, 0,                /* 11-13 */
        -1.5f, 2,      0,     -0.5f, 2,     0,    0.5f, 2,     0, 1.5f, 2,    0, /* 14-17 */
        0,     -0.05f, -0.5f, 0.25f, 0.05f, -0.5f};                              /* 18-19 */
    static const uint32_t sizes[] = {3, 4, 4, 3, 3, 4, 4, 3, 3, 4, 4, 3, 3, 3};
    static const uint32_t idx[] = {
        0, 5,  1,  1, 5,  6,  2, 2, 6,  7,  3, 3, 7,  4,  /* the slit's strip */
        0, 1,  8,  1, 2,  9,  8, 2, 3,  10, 9, 3, 4,  10, /* upper lip */
        0, 11, 5,  5, 11, 12, 6, 6, 12, 13, 7, 7, 13, 4,  /* lower lip */
        2, 18, 19, 6, 19, 18}; /* with `bag`: behind the slit, from either mid */
    float p[COUNT_OF(xyz)];
    for (size_t k = 0; k < COUNT_OF(xyz); k++)
        p[k] = xyz[k] * scale;
    fm_landmark_desc lm[] = {{"mouth_corner_r", 0}, {"mouth_corner_l", 4}, {"lip_upper_mid", 2},
                             {"lip_lower_mid", 6},  {"eye_outer_r", 14},   {"eye_inner_r", 15},
                             {"eye_inner_l", 16},   {"eye_outer_l", 17}};
    fm_mesh_desc md;
    fm_mesh_desc_default(&md);
    md.vertex_count = 20;
    md.positions = p;
    md.polygon_count = COUNT_OF(sizes) - (bag ? 0 : 2);
    md.polygon_sizes = sizes;
    md.indices = idx;
    md.index_count = COUNT_OF(idx) - (bag ? 0 : 6);
    md.landmarks = lm;
    md.landmark_count = COUNT_OF(lm);
    fm_mesh *mesh = NULL;
    fm_error err;
    assert_int_equal(fm_mesh_create(&md, &mesh, &err), FM_OK);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.flags = FM_PREPARE_MOUTH;
    fm_mesh *out = NULL;
    info->struct_size = (uint32_t)sizeof *info;
    *result = fm_mesh_prepare(mesh, &d, &out, info, &err);
    fm_mesh_destroy(mesh);
    return out;
}

static void hand_made_slit_loses_exactly_its_strip(void **state)
{
    (void)state;
    fm_mesh_prepare_info info;
    fm_result r;
    fm_mesh *out = hand_mouth(1.0f, 0, &info, &r);
    assert_int_equal(r, FM_OK);
    assert_int_equal(info.mouth_polygons_removed, 4);
    assert_int_equal(info.eye_polygons_removed[0], 0);
    fm_mesh_info mi = fm_test_mesh_info(out);
    assert_int_equal(mi.polygon_count, 8);
    assert_int_equal(mi.polygon_first[0], 0);
    assert_int_equal(mi.indices[0], 0); /* the first upper lip triangle comes first */
    assert_int_equal(mi.indices[1], 1);
    assert_int_equal(mi.indices[2], 8);
    assert_false(joined(out, 2, 6));
    assert_false(joined(out, 1, 5));
    fm_mesh_destroy(out);
    /* The same at another scale. */
    out = hand_mouth(1000.0f, 0, &info, &r);
    assert_int_equal(r, FM_OK);
    assert_int_equal(info.mouth_polygons_removed, 4);
    fm_mesh_destroy(out);
    /* Polygons behind the opening (a mouth bag, an eyeball) reach across the slit from the mids
     * but lie 2.5 gaps behind it: they stay. */
    out = hand_mouth(1.0f, 1, &info, &r);
    assert_int_equal(r, FM_OK);
    assert_int_equal(info.mouth_polygons_removed, 4);
    assert_int_equal(fm_test_mesh_info(out).polygon_count, 10);
    assert_true(joined(out, 2, 18));
    assert_true(joined(out, 6, 19));
    fm_mesh_destroy(out);
}

static void mediapipe_face_opens_mouth_and_eyes(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    for (int iris = 0; iris < 2; iris++) {
        fm_mesh *mesh = fm_test_mediapipe(iris);
        fm_mesh_prepare_info info;
        fm_mesh *out = fm_test_prepare_mediapipe(mesh, 0, &info);
        print_message("MediaPipe %s: removed mouth %u, eyes %u %u\n", iris ? "478" : "468",
                      (unsigned)info.mouth_polygons_removed, (unsigned)info.eye_polygons_removed[0],
                      (unsigned)info.eye_polygons_removed[1]);
        /* Every bridging polygon of the inner contours is gone, and nothing else. */
        uint32_t bridged[3];
        check_removed_bridges(mesh, out, bridged);
        assert_int_equal(bridged[0], 18);
        assert_int_equal(bridged[1], 14);
        assert_int_equal(bridged[2], 14);
        assert_int_equal(info.mouth_polygons_removed, 18);
        assert_int_equal(info.eye_polygons_removed[0], 14);
        assert_int_equal(info.eye_polygons_removed[1], 14);
        assert_int_equal(info.vertices_added, 0);
        assert_null(fm_test_mesh_info(out).vertex_source);
        assert_false(joined(out, 13, 14));
        assert_false(joined(out, 386, 374));
        assert_false(joined(out, 159, 145));
        assert_true(joined(mesh, 13, 14));
        /* The landmarks are the table's. */
        assert_int_equal(fm_test_landmark(out, "lip_upper_mid"), 13);
        assert_int_equal(fm_test_mesh_info(out).landmark_count, iris ? 22 : 20);
        fm_mesh_destroy(out);
        /* Flags choose the parts. */
        out = fm_test_prepare_mediapipe(mesh, FM_PREPARE_MOUTH, &info);
        assert_int_equal(info.mouth_polygons_removed, 18);
        assert_int_equal(info.eye_polygons_removed[0] + info.eye_polygons_removed[1], 0);
        assert_true(joined(out, 386, 374));
        fm_mesh_destroy(out);
        out = fm_test_prepare_mediapipe(mesh, FM_PREPARE_EYES, &info);
        assert_int_equal(info.mouth_polygons_removed, 0);
        assert_int_equal(info.eye_polygons_removed[0], 14);
        assert_true(joined(out, 13, 14));
        /* Preparing again finds nothing left to open. */
        fm_mesh *again = fm_test_prepare_mediapipe(out, 0, &info);
        assert_int_equal(info.mouth_polygons_removed, 18);
        assert_int_equal(info.eye_polygons_removed[0] + info.eye_polygons_removed[1], 0);
        fm_mesh_destroy(again);
        fm_mesh_destroy(out);
        fm_mesh_destroy(mesh);
    }
}

static void builtin_face_is_open_already(void **state)
{
    (void)state;
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_mesh *face = fm_test_builtin_face(detail);
        fm_mesh_prepare_info info;
        memset(&info, 0xff, sizeof info);
        info.struct_size = (uint32_t)sizeof info;
        fm_mesh *out = NULL;
        fm_error err;
        assert_int_equal(fm_mesh_prepare(face, NULL, &out, &info, &err), FM_OK);
        assert_int_equal(info.mouth_polygons_removed, 0);
        assert_int_equal(info.eye_polygons_removed[0], 0);
        assert_int_equal(info.eye_polygons_removed[1], 0);
        /* Its lips are apart in the topology, though they touch: nothing is cut. */
        assert_int_equal(info.vertices_added, 0);
        fm_mesh_info a = fm_test_mesh_info(face), b = fm_test_mesh_info(out);
        assert_int_equal(a.vertex_count, b.vertex_count);
        assert_null(b.vertex_source);
        assert_int_equal(a.polygon_count, b.polygon_count);
        assert_int_equal(a.group_count, b.group_count);
        assert_int_equal(a.landmark_count, b.landmark_count);
        assert_memory_equal(a.indices, b.indices, a.index_count * sizeof(uint32_t));
        for (uint32_t g = 0; g < a.group_count; g++) {
            fm_vertex_group_desc ga = fm_test_group_at(face, g), gb = fm_test_group_at(out, g);
            assert_string_equal(ga.name, gb.name);
            assert_int_equal(ga.count, gb.count);
            assert_memory_equal(ga.vertices, gb.vertices, ga.count * sizeof(uint32_t));
            assert_memory_equal(ga.weights, gb.weights, ga.count * sizeof(float));
        }
        fm_mesh_destroy(out);
        fm_mesh_destroy(face);
    }
}

/* A turned, scaled and moved copy of the MediaPipe face loses the same polygons. */
static void prepare_is_equivariant(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = fm_test_mediapipe(0);
    fm_mesh_prepare_info info0;
    fm_mesh *ref = fm_test_prepare_mediapipe(mesh, 0, &info0);
    fm_mesh_info ri = fm_test_mesh_info(ref);
    static const double scales[] = {0.001, 37.0, 1000.0};
    uint32_t seed = 7;
    for (size_t s = 0; s < COUNT_OF(scales); s++) {
        /* Turned at random and moved up to 10 units of the face's own size. */
        fm_test_similarity m = fm_test_random_similarity(&seed, scales[s], 10.0, 1.0);
        fm_mesh *moved = fm_test_transformed_copy(mesh, &m, 1);
        fm_mesh_prepare_info info;
        fm_mesh *out = fm_test_prepare_mediapipe(moved, 0, &info);
        assert_int_equal(info.mouth_polygons_removed, info0.mouth_polygons_removed);
        assert_int_equal(info.eye_polygons_removed[0], info0.eye_polygons_removed[0]);
        assert_int_equal(info.eye_polygons_removed[1], info0.eye_polygons_removed[1]);
        fm_mesh_info oi = fm_test_mesh_info(out);
        assert_int_equal(oi.polygon_count, ri.polygon_count);
        assert_memory_equal(oi.indices, ri.indices, ri.index_count * sizeof(uint32_t));
        fm_mesh_destroy(out);
        fm_mesh_destroy(moved);
    }
    fm_mesh_destroy(ref);
    fm_mesh_destroy(mesh);
}

static void prepare_failures_leave_out_null(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(1);
    fm_mesh *out = (fm_mesh *)(void *)state;
    fm_error err;
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.flags, FM_PREPARE_MOUTH | FM_PREPARE_EYES);

    assert_int_equal(fm_mesh_prepare(NULL, &d, &out, NULL, &err), FM_ERR_INVALID_ARG);
    assert_null(out);
    assert_non_null(strstr(err.message, "fm_mesh_prepare: "));
    assert_int_equal(fm_mesh_prepare(face, &d, NULL, NULL, &err), FM_ERR_INVALID_ARG);

    out = (fm_mesh *)(void *)state;
    d.struct_size = 2;
    assert_int_equal(fm_mesh_prepare(face, &d, &out, NULL, &err), FM_ERR_INVALID_ARG);
    assert_null(out);
    fm_mesh_prepare_desc_default(&d);
    d.flags = 4;
    out = (fm_mesh *)(void *)state;
    assert_int_equal(fm_mesh_prepare(face, &d, &out, NULL, &err), FM_ERR_INVALID_ARG);
    assert_null(out);
    assert_string_equal(err.message,
                        "fm_mesh_prepare: flags 0x4 has bits that are no FM_PREPARE_* flag (0x4)");
    fm_mesh_prepare_desc_default(&d);
    d.reserved = 1;
    assert_int_equal(fm_mesh_prepare(face, &d, &out, NULL, &err), FM_ERR_INVALID_ARG);
    fm_mesh_prepare_desc_default(&d);
    fm_mesh_prepare_info info;
    info.struct_size = 0;
    assert_int_equal(fm_mesh_prepare(face, &d, &out, &info, &err), FM_ERR_INVALID_ARG);
    assert_null(out);
    fm_mesh_destroy(face);

    /* A mesh without the landmarks the preparation needs. */
    fm_mesh *grid = fm_test_grid(4, 1.0f);
    out = (fm_mesh *)(void *)state;
    assert_int_equal(fm_mesh_prepare(grid, NULL, &out, NULL, &err), FM_ERR_NOT_FOUND);
    assert_null(out);
    assert_string_equal(err.message, "fm_mesh_prepare: the mesh has no landmark 'mouth_corner_l' "
                                     "(needed to find the mouth)");
    /* The corners all on one vertex: no face to work in. */
    fm_landmark_desc same[] = {{"mouth_corner_l", 0}, {"mouth_corner_r", 0}, {"eye_inner_l", 0},
                               {"eye_inner_r", 0},    {"eye_outer_l", 0},    {"eye_outer_r", 0},
                               {"lip_upper_mid", 0}};
    d.landmarks = same;
    d.landmark_count = COUNT_OF(same);
    d.flags = FM_PREPARE_MOUTH;
    assert_int_equal(fm_mesh_prepare(grid, &d, &out, NULL, &err), FM_ERR_DEGENERATE);
    assert_null(out);
    /* Eyes need their lid mids. */
    d.landmark_count = 6;
    d.flags = FM_PREPARE_EYES;
    assert_int_equal(fm_mesh_prepare(grid, &d, &out, NULL, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "'eyelid_upper_mid_l'"));
    fm_mesh_destroy(grid);
}

/* A mesh that is nothing but the slit's strip would lose every polygon. */
static void nothing_left_is_degenerate(void **state)
{
    (void)state;
    static const float xyz[] = {-1,    0, 0, 0,     0.1f, 0, 1,    0, 0, 0,    -0.1f, 0,
                                -1.5f, 2, 0, -0.5f, 2,    0, 0.5f, 2, 0, 1.5f, 2,     0};
    static const uint32_t idx[] = {0, 3, 1, 1, 3, 2};
    fm_landmark_desc lm[] = {{"mouth_corner_r", 0}, {"mouth_corner_l", 2}, {"lip_upper_mid", 1},
                             {"lip_lower_mid", 3},  {"eye_outer_r", 4},    {"eye_inner_r", 5},
                             {"eye_inner_l", 6},    {"eye_outer_l", 7}};
    fm_mesh_desc md;
    fm_mesh_desc_default(&md);
    md.vertex_count = 8;
    md.positions = xyz;
    md.polygon_count = 2;
    md.indices = idx;
    md.index_count = 6;
    md.landmarks = lm;
    md.landmark_count = COUNT_OF(lm);
    fm_mesh *mesh = NULL, *out = NULL;
    fm_error err;
    assert_int_equal(fm_mesh_create(&md, &mesh, &err), FM_OK);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.flags = FM_PREPARE_MOUTH;
    assert_int_equal(fm_mesh_prepare(mesh, &d, &out, NULL, &err), FM_ERR_DEGENERATE);
    assert_null(out);
    fm_mesh_destroy(mesh);
}

/* ---------------------------------------------------------------------------------------------
 * Cutting a mouth or eye closed as one sheet */

/* The built-in face with its mouth closed as one sheet: each lower lip copy, which coincides
 * with its upper copy at rest, is welded into it (the polygons rewritten, the copy dropped and
 * the vertices after it renumbered), and the groups dropped, as a scan has none. weld[v] (3 v
 * entries, malloc'd) is the welded id of the face's vertex v; *welded how many were dropped. */
static fm_mesh *weld_builtin_mouth(const fm_mesh *face, uint32_t **weld_out, uint32_t *welded)
{
    fm_mesh_info fi = fm_test_mesh_info(face);
    float *p = fm_test_positions(face);
    unsigned char *lip = fm_test_lip_classes(face);
    uint32_t n = fi.vertex_count;
    uint32_t *into = malloc(n * sizeof *into), *weld = malloc(n * sizeof *weld);
    assert_true(into && weld);
    /* A lower lip copy (in lips_lower only) welds into the upper lip copy at its position. */
    for (uint32_t v = 0; v < n; v++) {
        into[v] = v;
        if (lip[v] != 2)
            continue;
        for (uint32_t u = 0; u < n; u++)
            if (lip[u] == 1 && memcmp(p + 3 * u, p + 3 * v, 3 * sizeof(float)) == 0)
                into[v] = u;
    }
    uint32_t next = 0;
    *welded = 0;
    for (uint32_t v = 0; v < n; v++)
        if (into[v] == v)
            weld[v] = next++;
        else
            (*welded)++;
    for (uint32_t v = 0; v < n; v++)
        weld[v] = weld[into[v]];
    /* The kept vertices at their welded ids; the polygons and landmarks renamed. */
    fm_test_mesh_copy c;
    fm_test_mesh_copy_open(&c, face);
    for (uint32_t v = 0; v < n; v++)
        if (into[v] == v)
            memcpy(c.positions + 3 * weld[v], p + 3 * v, 3 * sizeof(float));
    for (uint32_t k = 0; k < fi.index_count; k++)
        c.indices[k] = weld[fi.indices[k]];
    for (uint32_t k = 0; k < c.desc.landmark_count; k++)
        c.landmarks[k].vertex = weld[c.landmarks[k].vertex];
    c.desc.vertex_count = next;
    c.desc.groups = NULL;
    c.desc.group_count = 0;
    fm_mesh *mesh = fm_test_mesh_copy_create(&c);
    fm_test_mesh_copy_close(&c);
    free(p);
    free(lip);
    free(into);
    *weld_out = weld;
    return mesh;
}

/* The distance between the midpoints of the eyes' corners: the preparation's unit. */
static double corner_eye_distance(const fm_mesh *mesh)
{
    float *p = fm_test_positions(mesh);
    static const char *const names[4] = {"eye_inner_l", "eye_outer_l", "eye_inner_r",
                                         "eye_outer_r"};
    double e[2][3];
    for (int s = 0; s < 2; s++)
        for (int i = 0; i < 3; i++)
            e[s][i] = 0.5 * (p[3 * fm_test_landmark(mesh, names[2 * s]) + i] +
                             p[3 * fm_test_landmark(mesh, names[2 * s + 1]) + i]);
    free(p);
    double d0 = e[0][0] - e[1][0], d1 = e[0][1] - e[1][1], d2 = e[0][2] - e[1][2];
    return sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

/* The welded built-in face is cut back along exactly the welded line: the cut mesh is the
 * built-in face but for the vertex names, and it rigs into a mouth that opens. */
static void one_sheet_mouth_is_cut_along_the_lip_line(void **state)
{
    (void)state;
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_mesh *face = fm_test_builtin_face(detail);
        uint32_t *weld, welded;
        fm_mesh *sheet = weld_builtin_mouth(face, &weld, &welded);
        fm_mesh_info fi = fm_test_mesh_info(face), si = fm_test_mesh_info(sheet);
        assert_above(welded, 4);
        uint32_t mid = fm_test_landmark(sheet, "lip_upper_mid");
        assert_int_equal(fm_test_landmark(sheet, "lip_lower_mid"), mid);

        fm_mesh_prepare_info info;
        memset(&info, 0xff, sizeof info);
        info.struct_size = (uint32_t)sizeof info;
        fm_mesh *out = NULL;
        fm_error err;
        assert_int_equal(fm_mesh_prepare(sheet, NULL, &out, &info, &err), FM_OK);
        print_message("detail %u: welded %u lip vertices, the cut added %u\n", (unsigned)detail,
                      (unsigned)welded, (unsigned)info.vertices_added);
        /* The line's vertices between the corners are the welded ones. */
        assert_int_equal(info.vertices_added, welded);
        assert_int_equal(info.mouth_polygons_removed, 0);
        assert_int_equal(info.eye_polygons_removed[0] + info.eye_polygons_removed[1], 0);
        fm_mesh_info oi = fm_test_mesh_info(out);
        assert_int_equal(oi.vertex_count, si.vertex_count + welded);
        assert_int_equal(oi.vertex_count, fi.vertex_count);
        assert_non_null(oi.vertex_source);
        assert_null(si.vertex_source);
        /* The map: the input's vertices are themselves; each copy's source is a welded one. */
        uint32_t *copy_of = malloc(si.vertex_count * sizeof *copy_of);
        assert_non_null(copy_of);
        memset(copy_of, 0xff, si.vertex_count * sizeof *copy_of);
        for (uint32_t v = 0; v < oi.vertex_count; v++) {
            if (v < si.vertex_count) {
                assert_int_equal(oi.vertex_source[v], v);
                continue;
            }
            uint32_t src = oi.vertex_source[v];
            assert_below(src, si.vertex_count);
            assert_int_equal(copy_of[src], UINT32_MAX); /* one copy each */
            copy_of[src] = v;
        }
        /* The face's vertex o is the cut mesh's rename[o]: a lower lip copy is the copy of the
         * vertex it was welded into. */
        uint32_t *rename = malloc(fi.vertex_count * sizeof *rename);
        assert_non_null(rename);
        for (uint32_t o = 0; o < fi.vertex_count; o++) {
            int dropped = 0; /* welded into an earlier vertex */
            for (uint32_t u = 0; u < o && !dropped; u++)
                dropped = weld[u] == weld[o];
            rename[o] = dropped ? copy_of[weld[o]] : weld[o];
            assert_below(rename[o], oi.vertex_count);
        }
        /* The same polygons, corner UVs, positions and rest normals. */
        assert_int_equal(oi.polygon_count, fi.polygon_count);
        assert_int_equal(oi.index_count, fi.index_count);
        for (uint32_t k = 0; k < fi.index_count; k++)
            assert_int_equal(oi.indices[k], rename[fi.indices[k]]);
        assert_memory_equal(oi.polygon_first, fi.polygon_first,
                            (fi.polygon_count + 1) * sizeof(uint32_t));
        assert_memory_equal(oi.corner_uvs, fi.corner_uvs, 2 * fi.index_count * sizeof(float));
        float *pf = fm_test_positions(face), *po = fm_test_positions(out);
        float *nf = malloc(12 * (size_t)fi.vertex_count),
              *no = malloc(12 * (size_t)fi.vertex_count);
        assert_true(nf && no);
        assert_int_equal(fm_mesh_compute_normals(face, NULL, 12, nf, 12), FM_OK);
        assert_int_equal(fm_mesh_compute_normals(out, NULL, 12, no, 12), FM_OK);
        for (uint32_t o = 0; o < fi.vertex_count; o++) {
            assert_memory_equal(po + 3 * rename[o], pf + 3 * o, 3 * sizeof(float));
            assert_memory_equal(no + 3 * rename[o], nf + 3 * o, 3 * sizeof(float));
        }
        /* The lower mid moved to its copy; the upper one stayed. */
        assert_int_equal(fm_test_landmark(out, "lip_upper_mid"), mid);
        assert_int_equal(fm_test_landmark(out, "lip_lower_mid"), copy_of[mid]);
        assert_int_equal(fm_test_landmark(out, "lip_lower_mid"),
                         rename[fm_test_landmark(face, "lip_lower_mid")]);
        assert_false(joined(out, mid, copy_of[mid]));

        /* Rigged, the jaw opens the mouth. */
        fm_rig *rig = fm_test_landmark_rig(out, NULL);
        float *open = fm_test_pose(rig, "AU26", 1.0f);
        double opened = fm_test_distance(open, mid, copy_of[mid]) / corner_eye_distance(out);
        print_message("detail %u: AU26 parts the lip mids by %.3f eye distances\n",
                      (unsigned)detail, opened);
        assert_above(opened, 0.20);
        free(open);
        fm_rig_destroy(rig);

        free(nf);
        free(no);
        free(pf);
        free(po);
        free(rename);
        free(copy_of);
        free(weld);
        fm_mesh_destroy(out);
        fm_mesh_destroy(sheet);
        fm_mesh_destroy(face);
    }
}

/* A flat face on a grid of quads split into triangles (the diagonals alternate), spaced 0.5:
 * columns x = -4 .. 4, rows y = -3 .. 5. The mouth line is the row y = 0 between x = +-1.5,
 * the eyes' lines the row y = 3 between x = +-1 and +-3. The mouth's mids are one vertex
 * (0, 0), the right eye's too (-2, 3); the left eye's are neighbours, (2, 3) and (2.5, 3).
 * Positions go through `turn` (a rotation), then scale and shift. */
#define GRID_COLS 17u
#define GRID_ROWS 17u
static uint32_t grid_at(double x, double y)
{
    return (uint32_t)lround((y + 3.0) * 2.0) * GRID_COLS + (uint32_t)lround((x + 4.0) * 2.0);
}

static fm_mesh *closed_grid_face(double turn[3][3], double scale, double shift)
{
    float p[3 * GRID_COLS * GRID_ROWS];
    for (uint32_t j = 0; j < GRID_ROWS; j++)
        for (uint32_t i = 0; i < GRID_COLS; i++) {
            double q[3] = {-4.0 + 0.5 * i, -3.0 + 0.5 * j, 0.0};
            for (int k = 0; k < 3; k++)
                p[3 * (j * GRID_COLS + i) + k] =
                    (float)(scale * (turn[k][0] * q[0] + turn[k][1] * q[1] + turn[k][2] * q[2]) +
                            shift);
        }
    uint32_t idx[6 * (GRID_COLS - 1) * (GRID_ROWS - 1)], k = 0;
    for (uint32_t j = 0; j + 1 < GRID_ROWS; j++)
        for (uint32_t i = 0; i + 1 < GRID_COLS; i++) {
            uint32_t a = j * GRID_COLS + i, b = a + 1, c = a + GRID_COLS, d = c + 1;
            if ((i + j) % 2) {
                uint32_t t[6] = {a, b, d, a, d, c};
                memcpy(idx + k, t, sizeof t);
            } else {
                uint32_t t[6] = {a, b, c, b, d, c};
                memcpy(idx + k, t, sizeof t);
            }
            k += 6;
        }
    fm_landmark_desc lm[] = {
        {"mouth_corner_l", grid_at(1.5, 0)},    {"mouth_corner_r", grid_at(-1.5, 0)},
        {"lip_upper_mid", grid_at(0, 0)},       {"lip_lower_mid", grid_at(0, 0)},
        {"eye_inner_l", grid_at(1, 3)},         {"eye_outer_l", grid_at(3, 3)},
        {"eye_inner_r", grid_at(-1, 3)},        {"eye_outer_r", grid_at(-3, 3)},
        {"eyelid_upper_mid_l", grid_at(2, 3)},  {"eyelid_lower_mid_l", grid_at(2.5, 3)},
        {"eyelid_upper_mid_r", grid_at(-2, 3)}, {"eyelid_lower_mid_r", grid_at(-2, 3)},
        {"nose_tip", grid_at(0, 1.5)}};
    fm_mesh_desc md;
    fm_mesh_desc_default(&md);
    md.vertex_count = GRID_COLS * GRID_ROWS;
    md.positions = p;
    md.polygon_count = k / 3;
    md.indices = idx;
    md.index_count = k;
    md.landmarks = lm;
    md.landmark_count = COUNT_OF(lm);
    fm_mesh *mesh = NULL;
    fm_error err;
    if (fm_mesh_create(&md, &mesh, &err) != FM_OK)
        fail_msg("%s", err.message);
    return mesh;
}

static double IDENTITY[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

static void closed_grid_face_is_cut_along_mouth_and_eyes(void **state)
{
    (void)state;
    fm_mesh *mesh = closed_grid_face(IDENTITY, 1.0, 0.0);
    fm_mesh_info mi = fm_test_mesh_info(mesh);
    fm_mesh_prepare_info info;
    info.struct_size = (uint32_t)sizeof info;
    fm_mesh *out = NULL;
    fm_error err;
    assert_int_equal(fm_mesh_prepare(mesh, NULL, &out, &info, &err), FM_OK);
    /* Mouth: x = -1 .. 1 (5 vertices), each eye: 3 between its corners. */
    assert_int_equal(info.vertices_added, 5 + 3 + 3);
    assert_int_equal(info.mouth_polygons_removed, 0);
    fm_mesh_info oi = fm_test_mesh_info(out);
    assert_int_equal(oi.vertex_count, mi.vertex_count + 11);
    assert_int_equal(oi.polygon_count, mi.polygon_count);
    float *p = fm_test_positions(out);
    /* Which vertices were cut, by their place. */
    int cut[GRID_COLS * GRID_ROWS] = {0};
    for (uint32_t v = mi.vertex_count; v < oi.vertex_count; v++) {
        uint32_t src = oi.vertex_source[v];
        assert_memory_equal(p + 3 * v, p + 3 * src, 3 * sizeof(float));
        double x = p[3 * src], y = p[3 * src + 1];
        int on_mouth = y == 0.0 && fabs(x) <= 1.0;
        int on_eye = y == 3.0 && fabs(x) >= 1.5 && fabs(x) <= 2.5;
        assert_true(on_mouth || on_eye);
        cut[src] = 1;
    }
    /* Every polygon at a cut vertex takes the copy when it lies below the line, the vertex
     * itself when above; the others are as they were. */
    for (uint32_t q = 0; q < oi.polygon_count; q++) {
        double cy = 0.0;
        for (uint32_t k = oi.polygon_first[q]; k < oi.polygon_first[q + 1]; k++)
            cy += p[3 * oi.indices[k] + 1] / 3.0;
        for (uint32_t k = oi.polygon_first[q]; k < oi.polygon_first[q + 1]; k++) {
            uint32_t v = oi.indices[k], was = mi.indices[k];
            double line = p[3 * v + 1];
            if (v >= mi.vertex_count) {
                assert_int_equal(oi.vertex_source[v], was);
                assert_below(cy, line);
            } else {
                assert_int_equal(v, was);
                if (cut[v])
                    assert_above(cy, line);
            }
        }
    }
    /* The lower mids are on the copies, the upper ones stayed. */
    uint32_t low = fm_test_landmark(out, "lip_lower_mid");
    assert_true(low >= mi.vertex_count && oi.vertex_source[low] == grid_at(0, 0));
    assert_int_equal(fm_test_landmark(out, "lip_upper_mid"), grid_at(0, 0));
    low = fm_test_landmark(out, "eyelid_lower_mid_l");
    assert_true(low >= mi.vertex_count && oi.vertex_source[low] == grid_at(2.5, 3));
    assert_int_equal(fm_test_landmark(out, "eyelid_upper_mid_l"), grid_at(2, 3));
    low = fm_test_landmark(out, "eyelid_lower_mid_r");
    assert_true(low >= mi.vertex_count && oi.vertex_source[low] == grid_at(-2, 3));
    assert_false(joined(out, grid_at(0, 0), fm_test_landmark(out, "lip_lower_mid")));
    /* The mouth only, by the flags. */
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.flags = FM_PREPARE_MOUTH;
    fm_mesh *mouth = NULL;
    assert_int_equal(fm_mesh_prepare(mesh, &d, &mouth, &info, &err), FM_OK);
    assert_int_equal(info.vertices_added, 5);
    assert_int_equal(fm_test_landmark(mouth, "eyelid_lower_mid_l"), grid_at(2.5, 3));
    /* Cut once, the slits are open: preparing again cuts nothing and gives no map. */
    fm_mesh *again = NULL;
    assert_int_equal(fm_mesh_prepare(out, NULL, &again, &info, &err), FM_OK);
    assert_int_equal(info.vertices_added, 0);
    assert_int_equal(info.mouth_polygons_removed, 0);
    assert_null(fm_test_mesh_info(again).vertex_source);
    assert_memory_equal(fm_test_mesh_info(again).indices, oi.indices,
                        oi.index_count * sizeof(uint32_t));
    fm_mesh_destroy(again);
    fm_mesh_destroy(mouth);
    free(p);
    fm_mesh_destroy(out);
    fm_mesh_destroy(mesh);
}

/* Turned, scaled and moved, the grid face is cut the same way. */
static void cut_is_equivariant(void **state)
{
    (void)state;
    fm_mesh *ref_mesh = closed_grid_face(IDENTITY, 1.0, 0.0);
    fm_mesh *ref = NULL;
    fm_error err;
    assert_int_equal(fm_mesh_prepare(ref_mesh, NULL, &ref, NULL, &err), FM_OK);
    fm_mesh_info ri = fm_test_mesh_info(ref);
    static const double scales[] = {0.001, 1000.0};
    for (size_t s = 0; s < COUNT_OF(scales); s++) {
        /* Looking along +x, turned 37 degrees about it. */
        double c = cos(37.0 * PI / 180.0), sn = sin(37.0 * PI / 180.0);
        double turn[3][3] = {{0, -sn, -c}, {0, c, -sn}, {1, 0, 0}};
        fm_mesh *mesh = closed_grid_face(turn, scales[s], 3.0 * scales[s]);
        fm_mesh *out = NULL;
        assert_int_equal(fm_mesh_prepare(mesh, NULL, &out, NULL, &err), FM_OK);
        fm_mesh_info oi = fm_test_mesh_info(out);
        assert_int_equal(oi.vertex_count, ri.vertex_count);
        assert_memory_equal(oi.indices, ri.indices, ri.index_count * sizeof(uint32_t));
        assert_memory_equal(oi.vertex_source, ri.vertex_source, ri.vertex_count * sizeof(uint32_t));
        fm_mesh_destroy(out);
        fm_mesh_destroy(mesh);
    }
    fm_mesh_destroy(ref);
    fm_mesh_destroy(ref_mesh);
}

/* Groups follow the cut: a copy is in its source's groups with its weight; UVs stay per corner. */
static void cut_copies_keep_groups_and_uvs(void **state)
{
    (void)state;
    fm_mesh *grid = closed_grid_face(IDENTITY, 1.0, 0.0);
    fm_mesh_info gi = fm_test_mesh_info(grid);
    float *uv = malloc(2 * gi.index_count * sizeof *uv);
    uint32_t all[GRID_COLS * GRID_ROWS],
        lips[3] = {grid_at(-0.5, 0), grid_at(0, 0), grid_at(0.5, 1)};
    float wall[GRID_COLS * GRID_ROWS], wlips[3] = {0.25f, 0.5f, 0.75f};
    assert_non_null(uv);
    for (uint32_t k = 0; k < gi.index_count; k++) {
        uv[2 * k] = (float)k;
        uv[2 * k + 1] = -(float)k;
    }
    for (uint32_t v = 0; v < gi.vertex_count; v++) {
        all[v] = v;
        wall[v] = (float)v / (float)gi.vertex_count;
    }
    fm_vertex_group_desc groups[] = {
        {"all", all, wall, gi.vertex_count}, {"some", lips, wlips, 3}, {"none", NULL, NULL, 0}};
    fm_test_mesh_copy c;
    fm_test_mesh_copy_open(&c, grid);
    c.desc.corner_uvs = uv;
    c.desc.groups = groups;
    c.desc.group_count = COUNT_OF(groups);
    fm_mesh *mesh = fm_test_mesh_copy_create(&c), *out = NULL;
    fm_test_mesh_copy_close(&c);
    fm_error err;
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.flags = FM_PREPARE_MOUTH;
    assert_int_equal(fm_mesh_prepare(mesh, &d, &out, NULL, &err), FM_OK);
    fm_mesh_info oi = fm_test_mesh_info(out);
    assert_int_equal(oi.vertex_count, gi.vertex_count + 5);
    assert_memory_equal(oi.corner_uvs, uv, 2 * gi.index_count * sizeof(float));
    fm_vertex_group_desc ga = fm_test_group_at(out, 0), gs = fm_test_group_at(out, 1);
    fm_vertex_group_desc gn = fm_test_group_at(out, 2);
    assert_int_equal(ga.count, oi.vertex_count);
    for (uint32_t k = 0; k < ga.count; k++) {
        assert_int_equal(ga.vertices[k], k);
        assert_float_exact(ga.weights[k], wall[oi.vertex_source[k]]);
    }
    /* (-0.5, 0) and (0, 0) are on the line and were cut; (0.5, 1) is above it. */
    assert_int_equal(gs.count, 5);
    for (uint32_t k = 3; k < 5; k++) {
        assert_above(gs.vertices[k], gi.vertex_count - 1);
        assert_int_equal(oi.vertex_source[gs.vertices[k]], lips[k - 3]);
        assert_float_exact(gs.weights[k], wlips[k - 3]);
    }
    assert_int_equal(gn.count, 0);
    fm_mesh_destroy(out);
    fm_mesh_destroy(mesh);
    free(uv);
    fm_mesh_destroy(grid);
}

/* The MediaPipe face with its eyes closed as one sheet: each lid contour's lower vertex moves
 * to the midpoint with its upper partner and is welded into it, which collapses the bridging
 * triangles (they are dropped). Cut, it must come back as the MediaPipe face with its eyes
 * prepared: the same polygons, the lower margins being the copies. (Its lips cannot be closed
 * so: beside each corner one triangle of either lip holds the same vertex outside the slit,
 * and welding lays the two on one another, a fold no real surface has.) */
static void mediapipe_closed_as_one_sheet_is_cut_back(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *mesh = fm_test_mediapipe(0);
    fm_mesh_info mi = fm_test_mesh_info(mesh);
    uint32_t n = mi.vertex_count, weld[468];
    fm_test_mesh_copy sheet_desc;
    fm_test_mesh_copy_open(&sheet_desc, mesh);
    float *p = sheet_desc.positions;
    uint32_t *sizes = sheet_desc.polygon_sizes, *idx = sheet_desc.indices;
    for (uint32_t v = 0; v < n; v++)
        weld[v] = v;
    uint32_t interior = 0;
    for (int k = 1; k < 3; k++) {
        const contour *c = &CONTOURS[k];
        assert_int_equal(c->n_upper, c->n_lower);
        for (size_t i = 1; i + 1 < c->n_upper; i++, interior++) {
            uint32_t u = c->upper[i], l = c->lower[i];
            weld[l] = u;
            for (int j = 0; j < 3; j++)
                p[3 * u + j] = p[3 * l + j] = 0.5f * (p[3 * u + j] + p[3 * l + j]);
        }
    }
    uint32_t polygons = 0, corners = 0;
    for (uint32_t q = 0; q < mi.polygon_count; q++) {
        uint32_t first = mi.polygon_first[q], m = mi.polygon_first[q + 1] - first;
        for (uint32_t k = 0; k < m; k++)
            idx[corners + k] = weld[mi.indices[first + k]];
        int distinct = 1;
        for (uint32_t a = 0; a < m; a++)
            for (uint32_t b = a + 1; b < m; b++)
                distinct &= idx[corners + a] != idx[corners + b];
        if (!distinct)
            continue;
        sizes[polygons++] = m;
        corners += m;
    }
    assert_int_equal(polygons, mi.polygon_count - 14 - 14);
    const fm_landmark_desc *table;
    uint32_t count;
    assert_int_equal(fm_known_landmarks("mediapipe", n, &table, &count), FM_OK);
    fm_landmark_desc lm[32];
    for (uint32_t k = 0; k < count; k++) {
        lm[k] = table[k];
        lm[k].vertex = weld[lm[k].vertex];
    }
    /* The welded-away vertices stay, loose; the UVs went with the dropped polygons. */
    sheet_desc.desc.polygon_count = polygons;
    sheet_desc.desc.index_count = corners;
    sheet_desc.desc.corner_uvs = NULL;
    sheet_desc.desc.landmarks = lm;
    sheet_desc.desc.landmark_count = count;
    fm_mesh *sheet = fm_test_mesh_copy_create(&sheet_desc), *out = NULL;
    fm_test_mesh_copy_close(&sheet_desc);
    fm_error err;
    fm_mesh_prepare_info info;
    info.struct_size = (uint32_t)sizeof info;
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.flags = FM_PREPARE_EYES;
    assert_int_equal(fm_mesh_prepare(sheet, &d, &out, &info, &err), FM_OK);
    print_message("MediaPipe, eyes closed as one sheet: %u lid vertices welded, %u cut\n",
                  (unsigned)interior, (unsigned)info.vertices_added);
    assert_int_equal(info.vertices_added, interior);
    assert_int_equal(info.mouth_polygons_removed + info.eye_polygons_removed[0] +
                         info.eye_polygons_removed[1],
                     0);
    /* The prepared face's polygons, with each lower contour vertex renamed to its copy. */
    fm_mesh_prepare_info ref_info;
    fm_mesh *ref = fm_test_prepare_mediapipe(mesh, FM_PREPARE_EYES, &ref_info);
    fm_mesh_info ri = fm_test_mesh_info(ref), oi = fm_test_mesh_info(out);
    uint32_t rename[468];
    for (uint32_t v = 0; v < n; v++)
        rename[v] = v;
    for (uint32_t v = n; v < oi.vertex_count; v++) {
        uint32_t src = oi.vertex_source[v], lower = UINT32_MAX;
        for (uint32_t l = 0; l < n; l++)
            if (weld[l] == src && l != src)
                lower = l;
        assert_int_not_equal(lower, UINT32_MAX);
        rename[lower] = v;
    }
    assert_int_equal(oi.polygon_count, ri.polygon_count);
    for (uint32_t k = 0; k < ri.index_count; k++)
        assert_int_equal(oi.indices[k], rename[ri.indices[k]]);
    assert_int_equal(fm_test_landmark(out, "eyelid_lower_mid_l"), rename[374]);
    assert_int_equal(fm_test_landmark(out, "eyelid_lower_mid_r"), rename[145]);
    fm_mesh_destroy(ref);
    fm_mesh_destroy(out);
    fm_mesh_destroy(sheet);
    fm_mesh_destroy(mesh);
}

static fm_result make_cut(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.allocator = allocator;
    fm_mesh *out = *made;
    fm_result r = fm_mesh_prepare(ctx, &d, &out, NULL, err);
    *made = out;
    return r;
}

static void cut_survives_every_allocation_failure(void **state)
{
    (void)state;
    fm_mesh *mesh = closed_grid_face(IDENTITY, 1.0, 0.0);
    fm_test_alloc ta;
    void *made = NULL;
    fm_error err;
    long n = fm_test_fail_each_allocation(&ta, 100, make_cut, mesh, &made, &err);
    assert_above(n, 10);
    assert_int_equal(fm_test_mesh_info(made).vertex_count, GRID_COLS * GRID_ROWS + 11);
    fm_mesh_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
    fm_mesh_destroy(mesh);
}

static fm_result make_prepared(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    const char *path = ctx;
    fm_mesh *face = fm_test_builtin_face(1);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.allocator = allocator;
    d.landmarks_path = path;
    fm_mesh *out = *made;
    fm_result r = fm_mesh_prepare(face, &d, &out, NULL, err);
    *made = out;
    fm_mesh_destroy(face);
    return r;
}

static void prepare_survives_every_allocation_failure(void **state)
{
    (void)state;
    const char *path = write_file("landmarks_alloc.json", "{\"landmarks\": {\"extra\": 3}}");
    fm_test_alloc ta;
    void *made = NULL;
    fm_error err;
    long n = fm_test_fail_each_allocation(&ta, 100, make_prepared, (void *)path, &made, &err);
    assert_above(n, 1);
    assert_int_equal(fm_test_landmark(made, "extra"), 3);
    fm_mesh_destroy(made);
    assert_int_equal(ta.live_blocks, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(mediapipe_tables_have_the_designed_ids),
        cmocka_unit_test(known_landmarks_refuse_unknown_topologies),
        cmocka_unit_test(mediapipe_ids_sit_where_their_names_say),
        cmocka_unit_test(landmarks_file_adds_and_replaces_by_name),
        cmocka_unit_test(landmarks_file_errors_name_the_position),
        cmocka_unit_test(landmarks_file_missing_is_an_io_error_naming_it),
        cmocka_unit_test(caller_landmarks_are_checked),
        cmocka_unit_test(hand_made_slit_loses_exactly_its_strip),
        cmocka_unit_test(mediapipe_face_opens_mouth_and_eyes),
        cmocka_unit_test(builtin_face_is_open_already),
        cmocka_unit_test(prepare_is_equivariant),
        cmocka_unit_test(prepare_failures_leave_out_null),
        cmocka_unit_test(nothing_left_is_degenerate),
        cmocka_unit_test(prepare_survives_every_allocation_failure),
        cmocka_unit_test(one_sheet_mouth_is_cut_along_the_lip_line),
        cmocka_unit_test(closed_grid_face_is_cut_along_mouth_and_eyes),
        cmocka_unit_test(cut_is_equivariant),
        cmocka_unit_test(cut_copies_keep_groups_and_uvs),
        cmocka_unit_test(mediapipe_closed_as_one_sheet_is_cut_back),
        cmocka_unit_test(cut_survives_every_allocation_failure),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
