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

/* The MediaPipe canonical face (468) or the one with irises (478), without landmarks. */
static fm_mesh *load_mediapipe(int iris)
{
    const char *path = fm_test_facedata(0, iris ? "mediapipe/face_model_with_iris.obj"
                                                : "mediapipe/canonical_face_model.obj");
    fm_mesh *mesh = NULL;
    fm_error err;
    if (fm_obj_load(path, NULL, &mesh, &err) != FM_OK)
        fail_msg("cannot load %s: %s", path, err.message);
    return mesh;
}

/* fm_mesh_prepare with the MediaPipe table of the mesh's vertex count and `flags`. */
static fm_mesh *prepare_mediapipe(const fm_mesh *mesh, uint32_t flags, fm_mesh_prepare_info *info)
{
    fm_mesh_info mi = fm_test_mesh_info(mesh);
    const fm_landmark_desc *table;
    uint32_t count;
    assert_int_equal(fm_known_landmarks("mediapipe", mi.vertex_count, &table, &count), FM_OK);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.flags = flags;
    d.landmarks = table;
    d.landmark_count = count;
    fm_mesh *out = NULL;
    fm_error err;
    info->struct_size = (uint32_t)sizeof *info;
    if (fm_mesh_prepare(mesh, &d, &out, info, &err) != FM_OK)
        fail_msg("fm_mesh_prepare failed: %s", err.message);
    assert_int_equal(err.code, FM_OK);
    return out;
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
    fm_mesh *mesh = load_mediapipe(1);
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
    expect_file_error("lm_utf8.json", "{\"landmarks\": {\"a\xff\": 1}}", FM_ERR_PARSE, 1, 16,
                      "landmark name is not valid UTF-8");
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
        fm_mesh *mesh = load_mediapipe(iris);
        fm_mesh_prepare_info info;
        fm_mesh *out = prepare_mediapipe(mesh, 0, &info);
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
        assert_false(joined(out, 13, 14));
        assert_false(joined(out, 386, 374));
        assert_false(joined(out, 159, 145));
        assert_true(joined(mesh, 13, 14));
        /* The landmarks are the table's. */
        assert_int_equal(fm_test_landmark(out, "lip_upper_mid"), 13);
        assert_int_equal(fm_test_mesh_info(out).landmark_count, iris ? 22 : 20);
        fm_mesh_destroy(out);
        /* Flags choose the parts. */
        out = prepare_mediapipe(mesh, FM_PREPARE_MOUTH, &info);
        assert_int_equal(info.mouth_polygons_removed, 18);
        assert_int_equal(info.eye_polygons_removed[0] + info.eye_polygons_removed[1], 0);
        assert_true(joined(out, 386, 374));
        fm_mesh_destroy(out);
        out = prepare_mediapipe(mesh, FM_PREPARE_EYES, &info);
        assert_int_equal(info.mouth_polygons_removed, 0);
        assert_int_equal(info.eye_polygons_removed[0], 14);
        assert_true(joined(out, 13, 14));
        /* Preparing again finds nothing left to open. */
        fm_mesh *again = prepare_mediapipe(out, 0, &info);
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
        fm_mesh_info a = fm_test_mesh_info(face), b = fm_test_mesh_info(out);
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
    fm_mesh *mesh = load_mediapipe(0);
    fm_mesh_info mi = fm_test_mesh_info(mesh);
    float *p = fm_test_positions(mesh);
    fm_mesh_prepare_info info0;
    fm_mesh *ref = prepare_mediapipe(mesh, 0, &info0);
    fm_mesh_info ri = fm_test_mesh_info(ref);
    static const double scales[] = {0.001, 37.0, 1000.0};
    for (size_t s = 0; s < COUNT_OF(scales); s++) {
        /* A rotation about the axis (1, 2, 3)/|.| by 1 + s radians (Rodrigues). */
        double ax[3] = {1, 2, 3}, n = sqrt(14.0), th = 1.0 + (double)s;
        for (int k = 0; k < 3; k++)
            ax[k] /= n;
        double c = cos(th), sn = sin(th), R[3][3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                R[i][j] = (i == j ? c : 0.0) + (1 - c) * ax[i] * ax[j];
        R[0][1] -= sn * ax[2], R[0][2] += sn * ax[1], R[1][0] += sn * ax[2];
        R[1][2] -= sn * ax[0], R[2][0] -= sn * ax[1], R[2][1] += sn * ax[0];
        float *q = malloc((size_t)mi.vertex_count * 3 * sizeof(float));
        assert_non_null(q);
        for (uint32_t v = 0; v < mi.vertex_count; v++)
            for (int i = 0; i < 3; i++)
                q[3 * v + i] = (float)(scales[s] * (R[i][0] * p[3 * v] + R[i][1] * p[3 * v + 1] +
                                                    R[i][2] * p[3 * v + 2]) +
                                       scales[s] * (5.0 + 3.0 * i));
        uint32_t *sizes = malloc(mi.polygon_count * sizeof(uint32_t));
        assert_non_null(sizes);
        for (uint32_t k = 0; k < mi.polygon_count; k++)
            sizes[k] = mi.polygon_first[k + 1] - mi.polygon_first[k];
        fm_mesh_desc md;
        fm_mesh_desc_default(&md);
        md.vertex_count = mi.vertex_count;
        md.positions = q;
        md.polygon_count = mi.polygon_count;
        md.polygon_sizes = sizes;
        md.indices = mi.indices;
        md.index_count = mi.index_count;
        fm_mesh *moved = NULL;
        fm_error err;
        assert_int_equal(fm_mesh_create(&md, &moved, &err), FM_OK);
        fm_mesh_prepare_info info;
        fm_mesh *out = prepare_mediapipe(moved, 0, &info);
        assert_int_equal(info.mouth_polygons_removed, info0.mouth_polygons_removed);
        assert_int_equal(info.eye_polygons_removed[0], info0.eye_polygons_removed[0]);
        assert_int_equal(info.eye_polygons_removed[1], info0.eye_polygons_removed[1]);
        fm_mesh_info oi = fm_test_mesh_info(out);
        assert_int_equal(oi.polygon_count, ri.polygon_count);
        assert_memory_equal(oi.indices, ri.indices, ri.index_count * sizeof(uint32_t));
        fm_mesh_destroy(out);
        fm_mesh_destroy(moved);
        free(sizes);
        free(q);
    }
    fm_mesh_destroy(ref);
    free(p);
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
