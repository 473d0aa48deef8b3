/* Rig files (lib/io/rig_file.c): written then read back, the default rig and a rig of every
 * muscle kind evaluate to the same bytes; files through the file system, with the mesh inline
 * or in an OBJ file beside; malformed files fail with their message at the right line:column;
 * allocation failures. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* ---- helpers ----------------------------------------------------------------------------- */

typedef struct sink {
    char *data;
    size_t size, cap;
    int fail_after; /* calls before the sink reports an error; -1: never */
} sink;

static int32_t to_sink(void *user, const void *data, size_t size)
{
    sink *s = user;
    if (s->fail_after == 0)
        return 1;
    if (s->fail_after > 0)
        s->fail_after--;
    if (s->size + size + 1 > s->cap) {
        s->cap = (s->size + size + 1) * 2;
        s->data = realloc(s->data, s->cap);
        assert_non_null(s->data);
    }
    memcpy(s->data + s->size, data, size);
    s->size += size;
    s->data[s->size] = '\0';
    return 0;
}

/* The rig file of rig (and ex, ph) as text, malloc'd. */
static char *write_text(const fm_rig *rig, const fm_expressions *ex, const fm_phonemes *ph,
                        const char *mesh_path, size_t *size)
{
    sink s = {NULL, 0, 0, -1};
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.mesh_path = mesh_path;
    fm_error err;
    if (fm_rig_write(rig, ex, ph, &d, to_sink, &s, &err) != FM_OK)
        fail_msg("%s", err.message);
    *size = s.size;
    return s.data;
}

typedef struct loaded {
    fm_rig *rig;
    fm_expressions *ex;
    fm_phonemes *ph;
} loaded;

static loaded parse_ok(const char *text, size_t size, int want_ex, int want_ph)
{
    loaded l = {NULL, NULL, NULL};
    fm_error err;
    if (fm_rig_parse(text, size, "rig.json", NULL, &l.rig, want_ex ? &l.ex : NULL,
                     want_ph ? &l.ph : NULL, &err) != FM_OK)
        fail_msg("%s", err.message);
    return l;
}

static void close_loaded(loaded *l)
{
    fm_phonemes_destroy(l->ph);
    fm_expressions_destroy(l->ex);
    fm_rig_destroy(l->rig);
}

/* The default rig at `detail` in `mode`, with the built-in expressions and default visemes. */
static loaded default_loaded(uint32_t detail, int32_t mode)
{
    loaded l = {fm_test_default_rig(detail, mode), NULL, NULL};
    fm_error err;
    if (fm_expressions_create(l.rig, NULL, &l.ex, &err) != FM_OK ||
        fm_phonemes_create(l.rig, NULL, &l.ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    return l;
}

/* The activations a set of action unit values gives on rig (as a face mixes them: the sum of
 * value * weight, clamped to each muscle's range). */
static void activations_of(const fm_rig *rig, const char *const *units, const float *values,
                           uint32_t count, float *act)
{
    fm_rig_info ri = fm_test_rig_info(rig);
    for (uint32_t m = 0; m < ri.muscle_count; m++)
        act[m] = 0.0f;
    for (uint32_t k = 0; k < count; k++) {
        uint32_t a;
        assert_int_equal(fm_rig_find_action_unit(rig, units[k], &a), FM_OK);
        fm_action_unit_desc u;
        fm_action_unit_desc_default(&u);
        assert_int_equal(fm_rig_get_action_unit(rig, a, &u), FM_OK);
        for (uint32_t c = 0; c < u.channel_count; c++) {
            uint32_t m;
            assert_int_equal(fm_muscles_find(ri.muscles, u.muscles[c], &m), FM_OK);
            act[m] += values[k] * u.weights[c];
        }
    }
    for (uint32_t m = 0; m < ri.muscle_count; m++) {
        fm_muscle_desc d;
        fm_muscle_desc_default(&d, FM_MUSCLE_LINEAR);
        assert_int_equal(fm_muscles_get_muscle(ri.muscles, m, &d, NULL), FM_OK);
        act[m] = act[m] < d.min_activation   ? d.min_activation
                 : act[m] > d.max_activation ? d.max_activation
                                             : act[m];
    }
}

/* The same unit values on both rigs evaluate to the same bytes. */
static void expect_same_frame(const fm_rig *a, const fm_rig *b, const char *const *units,
                              const float *values, uint32_t count, const char *what)
{
    fm_rig_info ia = fm_test_rig_info(a), ib = fm_test_rig_info(b);
    assert_int_equal(ia.muscle_count, ib.muscle_count);
    assert_int_equal(ia.vertex_count, ib.vertex_count);
    float *act_a = calloc(ia.muscle_count + 1, sizeof(float));
    float *act_b = calloc(ia.muscle_count + 1, sizeof(float));
    float *pa = calloc(3 * (size_t)ia.vertex_count, sizeof(float));
    float *pb = calloc(3 * (size_t)ia.vertex_count, sizeof(float));
    assert_true(act_a && act_b && pa && pb);
    activations_of(a, units, values, count, act_a);
    activations_of(b, units, values, count, act_b);
    assert_int_equal(fm_muscles_evaluate(ia.muscles, act_a, ia.muscle_count, pa, 12), FM_OK);
    assert_int_equal(fm_muscles_evaluate(ib.muscles, act_b, ib.muscle_count, pb, 12), FM_OK);
    if (memcmp(act_a, act_b, ia.muscle_count * sizeof(float)) != 0 ||
        memcmp(pa, pb, 3 * (size_t)ia.vertex_count * sizeof(float)) != 0)
        fail_msg("%s evaluates differently after the round trip", what);
    free(act_a);
    free(act_b);
    free(pa);
    free(pb);
}

/* Every action unit at 1, every expression at 1 and every viseme: the same bytes. */
static void expect_same_rig(const loaded *a, const loaded *b)
{
    fm_rig_info ia = fm_test_rig_info(a->rig), ib = fm_test_rig_info(b->rig);
    assert_int_equal(ia.action_unit_count, ib.action_unit_count);
    fm_muscles_info ma = fm_test_muscles_info(ia.muscles), mb = fm_test_muscles_info(ib.muscles);
    assert_int_equal(ma.mode, mb.mode);
    assert_true(ma.pair_count == mb.pair_count);
    static const float one = 1.0f;
    for (uint32_t u = 0; u < ia.action_unit_count; u++) {
        fm_action_unit_desc d;
        fm_action_unit_desc_default(&d);
        assert_int_equal(fm_rig_get_action_unit(a->rig, u, &d), FM_OK);
        expect_same_frame(a->rig, b->rig, &d.name, &one, 1, d.name);
    }
    if (a->ex) {
        fm_expressions_info ea = fm_test_expressions_info(a->ex);
        assert_int_equal(ea.expression_count, fm_test_expressions_info(b->ex).expression_count);
        for (uint32_t e = 0; e < ea.expression_count; e++) {
            fm_expression_desc xa, xb;
            fm_expression_desc_default(&xa);
            fm_expression_desc_default(&xb);
            assert_int_equal(fm_expressions_get(a->ex, e, &xa), FM_OK);
            assert_int_equal(fm_expressions_get(b->ex, e, &xb), FM_OK);
            assert_string_equal(xa.name, xb.name);
            expect_same_frame(a->rig, b->rig, xa.action_units, xa.values, xa.count, xa.name);
        }
    }
    if (a->ph) {
        for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
            fm_viseme_desc va, vb;
            fm_viseme_desc_default(&va);
            fm_viseme_desc_default(&vb);
            assert_int_equal(fm_phonemes_get_viseme(a->ph, v, &va), FM_OK);
            assert_int_equal(fm_phonemes_get_viseme(b->ph, v, &vb), FM_OK);
            assert_int_equal(va.count, vb.count);
            for (uint32_t k = 0; k < va.count; k++) {
                assert_string_equal(va.action_units[k], vb.action_units[k]);
                assert_true(fm_test_bits(va.values[k]) == fm_test_bits(vb.values[k]));
            }
            expect_same_frame(a->rig, b->rig, va.action_units, va.values, va.count, va.name);
        }
    }
}

/* Writes a, reads it back into b, checks they are the same rig and that writing b gives the
 * same text again. */
static void round_trip(const loaded *a, loaded *b)
{
    size_t size, again_size;
    char *text = write_text(a->rig, a->ex, a->ph, NULL, &size);
    *b = parse_ok(text, size, a->ex != NULL, a->ph != NULL);
    expect_same_rig(a, b);
    char *again = write_text(b->rig, b->ex, b->ph, NULL, &again_size);
    assert_int_equal(size, again_size);
    assert_memory_equal(text, again, size);
    free(again);
    free(text);
}

/* Saves a at path (with d, which may be NULL) and loads it back, with expressions and visemes;
 * checks that the loaded rig is the same. */
static loaded save_and_load(const loaded *a, const fm_rig_file_desc *d, const char *path)
{
    loaded b;
    memset(&b, 0, sizeof b);
    fm_error err;
    if (fm_rig_save(a->rig, a->ex, a->ph, d, path, &err) != FM_OK ||
        fm_rig_load(path, NULL, &b.rig, &b.ex, &b.ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    expect_same_rig(a, &b);
    return b;
}

/* ---- the default rig --------------------------------------------------------------------- */

static void default_rig_in(int32_t mode)
{
    loaded a = default_loaded(2, mode), b;
    round_trip(&a, &b);
    /* The loaded mesh keeps every group and landmark of the built-in face. */
    fm_mesh_info ma = fm_test_mesh_info(fm_test_rig_info(a.rig).mesh);
    fm_mesh_info mb = fm_test_mesh_info(fm_test_rig_info(b.rig).mesh);
    assert_int_equal(ma.group_count, mb.group_count);
    assert_int_equal(ma.landmark_count, mb.landmark_count);
    assert_int_equal(ma.polygon_count, mb.polygon_count);
    assert_non_null(mb.corner_uvs);
    close_loaded(&b);
    close_loaded(&a);
}

static void default_rig_round_trips_bit_for_bit_additive(void **state)
{
    (void)state;
    default_rig_in(FM_COMBINE_ADDITIVE);
}

static void default_rig_round_trips_bit_for_bit_sequential(void **state)
{
    (void)state;
    default_rig_in(FM_COMBINE_SEQUENTIAL);
}

/* A file written without expressions or visemes loads with the built-in expressions and the
 * default visemes. */
static void missing_expressions_and_visemes_are_the_defaults(void **state)
{
    (void)state;
    loaded a = default_loaded(1, FM_COMBINE_ADDITIVE);
    size_t size;
    char *text = write_text(a.rig, NULL, NULL, NULL, &size);
    assert_null(strstr(text, "\"expressions\""));
    assert_null(strstr(text, "\"visemes\""));
    loaded b = parse_ok(text, size, 1, 1);
    expect_same_rig(&a, &b);
    free(text);
    close_loaded(&b);
    close_loaded(&a);
}

/* ---- a rig of every muscle kind ---------------------------------------------------------- */

#define GRID 8 /* quads per side */

typedef struct kinds_rig {
    fm_mesh *mesh;
    fm_muscles *layer;
    loaded l;
} kinds_rig;

/* A grid of quads (z a gentle bowl) with UVs, a weighted group, a plain one and landmarks. */
static fm_mesh *kinds_mesh(void)
{
    enum { N = GRID + 1 };
    static float xyz[N * N * 3], uv[GRID * GRID * 8], jaw_w[N * N];
    static uint32_t sizes[GRID * GRID], idx[GRID * GRID * 4], jaw_v[N * N], half_v[N * N];
    uint32_t jn = 0, hn = 0;
    for (uint32_t j = 0; j < N; j++)
        for (uint32_t i = 0; i < N; i++) {
            uint32_t v = j * N + i;
            float x = (float)i / GRID - 0.5f, y = (float)j / GRID - 0.5f;
            xyz[3 * v] = x;
            xyz[3 * v + 1] = y;
            xyz[3 * v + 2] = 0.1f * (x * x + y * y);
            if (y < 0.0f) {
                jaw_v[jn] = v;
                jaw_w[jn++] = -y * 2.0f;
            }
            if (x > 0.0f)
                half_v[hn++] = v;
        }
    uint32_t p = 0;
    for (uint32_t j = 0; j < GRID; j++)
        for (uint32_t i = 0; i < GRID; i++, p++) {
            uint32_t v = j * N + i;
            const uint32_t c[4] = {v, v + 1, v + N + 1, v + N};
            sizes[p] = 4;
            for (int k = 0; k < 4; k++) {
                idx[4 * p + k] = c[k];
                uv[8 * p + 2 * k] = xyz[3 * c[k]] + 0.5f;
                uv[8 * p + 2 * k + 1] = xyz[3 * c[k] + 1] + 0.5f;
            }
        }
    const fm_vertex_group_desc groups[2] = {{"jaw", jaw_v, jaw_w, jn}, {"half", half_v, NULL, hn}};
    const fm_landmark_desc marks[2] = {{"chin", 4}, {"centre", N * N / 2}};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = N * N;
    d.positions = xyz;
    d.polygon_count = p;
    d.polygon_sizes = sizes;
    d.indices = idx;
    d.index_count = 4 * p;
    d.corner_uvs = uv;
    d.groups = groups;
    d.group_count = 2;
    d.landmarks = marks;
    d.landmark_count = 2;
    fm_mesh *mesh;
    fm_error err;
    if (fm_mesh_create(&d, &mesh, &err) != FM_OK)
        fail_msg("%s", err.message);
    return mesh;
}

static void kinds_open(kinds_rig *k, int32_t mode)
{
    k->mesh = kinds_mesh();
    fm_muscle_desc m[8];
    fm_muscle_desc_default(&m[0], FM_MUSCLE_LINEAR);
    m[0].name = "linear_masked";
    m[0].origin[0] = -0.3f;
    m[0].target[0] = 0.1f;
    m[0].target[1] = 0.05f;
    m[0].radius = 0.45f;
    m[0].weight_group = "half";
    fm_muscle_desc_default(&m[1], FM_MUSCLE_PINCH);
    m[1].name = "pinch_left";
    m[1].origin[1] = 0.2f;
    m[1].target[1] = 0.3f;
    m[1].radius = 0.3f;
    m[1].side = FM_SIDE_LEFT;
    m[1].side_plane_x = 0.01f;
    m[1].max_activation = 2.0f;
    fm_muscle_desc_default(&m[2], FM_MUSCLE_SPHINCTER);
    m[2].name = "sphincter_turned";
    m[2].radius = 0.4f;
    m[2].gain[0] = 0.6f;
    m[2].gain[1] = 0.3f;
    m[2].gain[2] = -0.2f;
    const float c = 0.866025388f, s = 0.5f; /* rows turned 30 degrees about z */
    const float axes[9] = {c, s, 0.0f, -s, c, 0.0f, 0.0f, 0.0f, 1.0f};
    memcpy(m[2].gain_axes, axes, sizeof axes);
    fm_muscle_desc_default(&m[3], FM_MUSCLE_WATERS);
    m[3].name = "waters";
    m[3].origin[0] = -0.4f;
    m[3].origin[1] = 0.3f;
    m[3].target[0] = 0.1f;
    m[3].target[1] = -0.1f;
    m[3].fall_start = 0.1f;
    m[3].fall_end = 0.5f;
    m[3].zone_degrees = 35.0f;
    m[3].min_activation = -1.0f;
    fm_muscle_desc_default(&m[4], FM_MUSCLE_ROTATION);
    m[4].name = "rotation_group";
    m[4].pivot[1] = 0.1f;
    m[4].pivot[2] = -0.3f;
    m[4].axis[0] = 0.9f;
    m[4].axis[1] = 0.1f;
    m[4].axis[2] = 0.05f;
    m[4].angle_per_unit = 0.35f;
    m[4].weight_group = "jaw";
    fm_muscle_desc_default(&m[5], FM_MUSCLE_ROTATION);
    m[5].name = "rotation_boxed";
    m[5].origin[0] = 0.2f;
    m[5].radius = 0.35f;
    m[5].pivot[0] = 0.2f;
    m[5].axis[0] = 0.3f;
    m[5].axis[1] = 0.7f;
    m[5].axis[2] = -0.2f;
    m[5].angle_per_unit = -0.5f;
    m[5].flags = FM_MUSCLE_HAS_BOX;
    const float lo[3] = {0.0f, -0.4f, -1.0f}, hi[3] = {0.45f, 0.3f, 1.0f};
    memcpy(m[5].box_min, lo, sizeof lo);
    memcpy(m[5].box_max, hi, sizeof hi);
    fm_muscle_desc_default(&m[6], FM_MUSCLE_LINEAR);
    m[6].name = "linear \"quoted\"\tname";
    m[6].target[2] = 0.2f;
    m[6].radius = 0.25f;
    m[6].side = FM_SIDE_RIGHT;
    /* A shape over vertices of both rows of 16 (its lists wrap at 16 and 3 a line). */
    static const uint32_t shape_v[18] = {1,  2,  3,  4,  5,  6,  7,  8,  10,
                                         11, 12, 13, 14, 15, 16, 17, 19, 20};
    static float shape_o[54];
    for (int i = 0; i < 54; i++)
        shape_o[i] = 0.01f * (float)(i % 7) - 0.02f;
    fm_muscle_desc_default(&m[7], FM_MUSCLE_SHAPE);
    m[7].name = "shape\\back";
    m[7].shape_vertices = shape_v;
    m[7].shape_offsets = shape_o;
    m[7].shape_count = 18;
    k->layer = fm_test_layer(k->mesh, m, 8, mode);

    const char *all[8] = {m[0].name, m[1].name, m[2].name, m[3].name,
                          m[4].name, m[5].name, m[6].name, m[7].name};
    const float w_all[8] = {1.0f, 0.5f, 0.75f, 2.0f, 1.0f, 0.3f, -0.5f, 0.8f};
    const float w_one[1] = {1.0f};
    fm_action_unit_desc units[9];
    units[0] = fm_test_action_unit("all", all, w_all, 8);
    units[0].number = 99;
    units[0].description = "every muscle, \"at once\"";
    for (int i = 0; i < 8; i++) {
        static const char *names[8] = {"U0", "U1", "U2", "U3", "U4", "U5", "U6", "U7"};
        units[i + 1] = fm_test_action_unit(names[i], &all[i], w_one, 1);
        units[i + 1].side = i % 3;
    }
    fm_rig_desc rd;
    fm_rig_desc_default(&rd);
    rd.muscles = k->layer;
    rd.action_units = units;
    rd.action_unit_count = 9;
    fm_error err;
    if (fm_rig_create(&rd, &k->l.rig, &err) != FM_OK)
        fail_msg("%s", err.message);
    const char *eu[2] = {"U2", "all"};
    const float ev[2] = {0.5f, 0.25f};
    fm_expression_desc ex[2] = {fm_test_expression("half", eu, ev, 2),
                                fm_test_expression("empty", NULL, NULL, 0)};
    fm_expressions_desc ed;
    fm_expressions_desc_default(&ed);
    ed.builtin = 0;
    ed.expressions = ex;
    ed.expression_count = 2;
    if (fm_expressions_create(k->l.rig, &ed, &k->l.ex, &err) != FM_OK)
        fail_msg("%s", err.message);
    /* A rig without the default units must give every viseme. */
    fm_viseme_desc vis[FM_VISEME_COUNT];
    const char *vu[2] = {"U1", "U3"};
    float vv[FM_VISEME_COUNT][2];
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        fm_viseme_desc_default(&vis[v]);
        vis[v].name = fm_viseme_name(v);
        vv[v][0] = (float)v / 15.0f;
        vv[v][1] = 1.0f - (float)v / 15.0f;
        vis[v].count = v == 0 ? 0 : 2;
        vis[v].action_units = vu;
        vis[v].values = vv[v];
    }
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    pd.visemes = vis;
    pd.viseme_count = FM_VISEME_COUNT;
    if (fm_phonemes_create(k->l.rig, &pd, &k->l.ph, &err) != FM_OK)
        fail_msg("%s", err.message);
}

static void kinds_close(kinds_rig *k)
{
    close_loaded(&k->l);
    fm_muscles_destroy(k->layer);
    fm_mesh_destroy(k->mesh);
}

/* Every muscle reads back as built: each field the same bits, its weight group, box and side. */
static void expect_same_muscles(const fm_rig *a, const fm_rig *b)
{
    const fm_muscles *la = fm_test_rig_info(a).muscles, *lb = fm_test_rig_info(b).muscles;
    uint32_t n = fm_test_muscles_info(la).muscle_count;
    for (uint32_t i = 0; i < n; i++) {
        fm_muscle_desc x, y;
        uint32_t ix, iy;
        fm_muscle_desc_default(&x, FM_MUSCLE_LINEAR);
        fm_muscle_desc_default(&y, FM_MUSCLE_LINEAR);
        assert_int_equal(fm_muscles_get_muscle(la, i, &x, &ix), FM_OK);
        assert_int_equal(fm_muscles_get_muscle(lb, i, &y, &iy), FM_OK);
        assert_string_equal(x.name, y.name);
        assert_int_equal(ix, iy);
        assert_true((x.weight_group == NULL) == (y.weight_group == NULL));
        if (x.weight_group)
            assert_string_equal(x.weight_group, y.weight_group);
        /* A shape's lists by value: the pointers are each rig's own. */
        assert_int_equal(x.shape_count, y.shape_count);
        if (x.shape_count) {
            assert_memory_equal(x.shape_vertices, y.shape_vertices,
                                x.shape_count * sizeof *x.shape_vertices);
            assert_memory_equal(x.shape_offsets, y.shape_offsets,
                                3 * x.shape_count * sizeof *x.shape_offsets);
        }
        x.shape_vertices = y.shape_vertices = NULL;
        x.shape_offsets = y.shape_offsets = NULL;
        x.name = y.name = NULL;
        x.weight_group = y.weight_group = NULL;
        if (memcmp(&x, &y, sizeof x) != 0)
            fail_msg("muscle %u '%s' reads back with other fields", (unsigned)i, x.name);
    }
}

static void kinds_in(int32_t mode)
{
    kinds_rig k;
    kinds_open(&k, mode);
    loaded b;
    round_trip(&k.l, &b);
    expect_same_muscles(k.l.rig, b.rig);
    /* Several units at once, negative and beyond-range values included. */
    const char *units[4] = {"all", "U3", "U4", "U6"};
    const float values[4] = {1.0f, -0.7f, 0.9f, 1.0f};
    expect_same_frame(k.l.rig, b.rig, units, values, 4, "a mix of units");
    close_loaded(&b);
    kinds_close(&k);
}

static void every_muscle_kind_round_trips_additive(void **state)
{
    (void)state;
    kinds_in(FM_COMBINE_ADDITIVE);
}

static void every_muscle_kind_round_trips_sequential(void **state)
{
    (void)state;
    kinds_in(FM_COMBINE_SEQUENTIAL);
}

/* The file says what the desc of each kind uses, by name, and nothing it does not. */
static void writer_gives_each_kind_its_own_fields(void **state)
{
    (void)state;
    kinds_rig k;
    kinds_open(&k, FM_COMBINE_ADDITIVE);
    size_t size;
    char *text = write_text(k.l.rig, k.l.ex, k.l.ph, NULL, &size);
    assert_non_null(strstr(text, "\"format\": \"facemuscle-rig\""));
    assert_non_null(strstr(text, "\"version\": 1"));
    assert_non_null(strstr(text, "\"kind\": \"waters\""));
    assert_non_null(strstr(text, "\"gain_axes\": [0.866025388, 0.5, 0"));
    assert_non_null(strstr(text, "\"box\": true"));
    assert_non_null(strstr(text, "\"side\": \"left\""));
    assert_non_null(strstr(text, "\"linear \\\"quoted\\\"\\u0009name\""));
    assert_non_null(strstr(text, "\"kind\": \"shape\""));
    assert_non_null(strstr(text, "\"shape\\\\back\""));
    /* One box only (rotation_boxed's); one gain_axes only (the sphincter's). */
    const char *box = strstr(text, "\"box\"");
    assert_null(strstr(box + 1, "\"box\""));
    const char *axes = strstr(text, "\"gain_axes\"");
    assert_null(strstr(axes + 1, "\"gain_axes\""));
    /* Every viseme, the silent one included. */
    assert_non_null(strstr(text, "\"sil\": {}"));
    free(text);
    kinds_close(&k);
}

/* ---- files --------------------------------------------------------------------------------- */

static void save_and_load_through_a_file(void **state)
{
    (void)state;
    loaded a = default_loaded(1, FM_COMBINE_ADDITIVE);
    loaded b = save_and_load(&a, NULL, FM_TEST_OUT_DIR "/rig_file_default.json");
    close_loaded(&b);
    fm_error err;

    /* A save into a folder that does not exist fails and leaves nothing. */
    assert_int_equal(
        fm_rig_save(a.rig, NULL, NULL, NULL, FM_TEST_OUT_DIR "/no/such/rig.json", &err), FM_ERR_IO);
    assert_non_null(strstr(err.message, "no/such/rig.json"));
    assert_int_equal(
        fm_rig_load(FM_TEST_OUT_DIR "/no/such/rig.json", NULL, &b.rig, NULL, NULL, &err),
        FM_ERR_IO);
    assert_null(b.rig);
    close_loaded(&a);
}

/* With mesh_path the file names an OBJ file, which the caller saves with fm_obj_save; loading
 * reads it from beside the rig file, with the rig file's groups and landmarks. */
static void mesh_in_an_obj_file_beside(void **state)
{
    (void)state;
    kinds_rig k;
    kinds_open(&k, FM_COMBINE_SEQUENTIAL);
    fm_error err;
    if (fm_obj_save(k.mesh, NULL, 12, FM_TEST_OUT_DIR "/rig_file_kinds.obj", &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.mesh_path = "rig_file_kinds.obj";
    loaded b = save_and_load(&k.l, &d, FM_TEST_OUT_DIR "/rig_file_kinds.json");
    expect_same_muscles(k.l.rig, b.rig);
    uint32_t v;
    assert_int_equal(fm_mesh_find_landmark(fm_test_rig_info(b.rig).mesh, "centre", &v), FM_OK);
    assert_int_equal(v, (GRID + 1) * (GRID + 1) / 2);
    close_loaded(&b);

    /* From memory, the path is relative to the current folder, which does not hold it. */
    size_t size;
    char *text = write_text(k.l.rig, NULL, NULL, "rig_file_no_such_mesh.obj", &size);
    fm_rig *rig;
    assert_int_equal(fm_rig_parse(text, size, "rig.json", NULL, &rig, NULL, NULL, &err), FM_ERR_IO);
    assert_null(rig);
    assert_non_null(strstr(err.message, "cannot read the mesh"));
    free(text);
    kinds_close(&k);
}

/* ---- malformed files ----------------------------------------------------------------------- */

/* A small valid rig; the cases below change one piece of it. */
static const char BASE[] =
    "{\"format\": \"facemuscle-rig\", \"version\": 1,\n"
    " \"mesh\": {\"positions\": [0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0],\n"
    "          \"indices\": [0, 1, 2, 2, 1, 3]},\n"
    " \"groups\": {\"g\": {\"vertices\": [0, 1], \"weights\": [1, 0.5]}},\n"
    " \"muscles\": [\n"
    "  {\"name\": \"m\", \"kind\": \"linear\", \"origin\": [0, 0, 0], \"target\": [1, 0, 0],\n"
    "   \"radius\": 2}\n"
    " ],\n"
    " \"action_units\": [\n"
    "  {\"name\": \"AU1\", \"channels\": {\"m\": 1}}\n"
    " ]\n"
    "}\n";

/* BASE with its first `from` replaced by `to` (from NULL: `to` alone), in a static buffer. */
static const char *base_with(const char *from, const char *to)
{
    static char buf[65536];
    if (!from) {
        snprintf(buf, sizeof buf, "%s", to);
        return buf;
    }
    const char *at = strstr(BASE, from);
    if (!at)
        fail_msg("'%s' is not in the base file", from);
    int n = snprintf(buf, sizeof buf, "%.*s%s%s", (int)(at - BASE), BASE, to, at + strlen(from));
    assert_true(n > 0 && (size_t)n < sizeof buf);
    return buf;
}

/* The 1-based line and column of the first `marker` in text. */
static void place_of(const char *text, const char *marker, uint32_t *line, uint32_t *column)
{
    const char *at = strstr(text, marker);
    if (!at)
        fail_msg("'%s' is not in the text", marker);
    *line = 1;
    const char *line_start = text;
    for (const char *c = text; c < at; c++)
        if (*c == '\n') {
            ++*line;
            line_start = c + 1;
        }
    *column = (uint32_t)(at - line_start) + 1;
}

/* a then b into dst (size bytes), which must hold them. */
static void join(char *dst, size_t size, const char *a, const char *b)
{
    size_t na = strlen(a), nb = strlen(b);
    assert_true(na + nb < size);
    memcpy(dst, a, na);
    memcpy(dst + na, b, nb + 1);
}

/* Parsing size bytes of text fails with code at line:column, with `words` in the message, with
 * no output and nothing left allocated; what it said is in *err. */
static void expect_failure_at(const char *text, size_t size, fm_result code, uint32_t line,
                              uint32_t column, const char *words, fm_error *err)
{
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.allocator = &ta.hooks;
    fm_rig *rig = (fm_rig *)(uintptr_t)1;
    fm_phonemes *ph = (fm_phonemes *)(uintptr_t)1;
    fm_result r = fm_rig_parse(text, size, "rig.json", &d, &rig, NULL, &ph, err);
    char where[64];
    snprintf(where, sizeof where, "rig.json:%u:%u: ", (unsigned)line, (unsigned)column);
    if (r != code || strncmp(err->message, where, strlen(where)) != 0 ||
        !strstr(err->message, words))
        fail_msg("expected %s at %s with \"%s\", got %s: %s", fm_result_string(code), where, words,
                 fm_result_string(r), err->message);
    assert_int_equal(err->code, code);
    assert_int_equal(err->line, line);
    assert_int_equal(err->column, column);
    assert_null(rig);
    assert_null(ph);
    if (ta.live_blocks != 0 || ta.live_bytes != 0)
        fail_msg("%s: %ld blocks (%lld bytes) left allocated", err->message, ta.live_blocks,
                 ta.live_bytes);
}

/* Parsing text fails with code, at the place of `marker`, with `words` in the message. */
static void expect_failure(const char *text, fm_result code, const char *marker, const char *words)
{
    uint32_t line, column;
    place_of(text, marker, &line, &column);
    fm_error err;
    expect_failure_at(text, strlen(text), code, line, column, words, &err);
}

static void the_base_file_reads(void **state)
{
    (void)state;
    loaded l = parse_ok(BASE, sizeof BASE - 1, 0, 0);
    assert_int_equal(fm_test_rig_info(l.rig).muscle_count, 1);
    close_loaded(&l);
    /* Unknown x- members anywhere in the form are ignored. */
    const char *text = base_with("\"radius\": 2", "\"radius\": 2, \"x-note\": {\"any\": [1, {}]}");
    char copy[4096];
    snprintf(copy, sizeof copy, "{\"x-tool\": \"mine\", %s", strchr(text, '{') + 1);
    l = parse_ok(copy, strlen(copy), 0, 0);
    close_loaded(&l);
    /* Its rig has none of the units of the built-in expressions: asking for them says so. */
    fm_rig *rig;
    fm_expressions *ex;
    fm_error err;
    assert_int_equal(fm_rig_parse(BASE, sizeof BASE - 1, "rig.json", NULL, &rig, &ex, NULL, &err),
                     FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "rig.json:1:1: the file has no expressions"));
}

static void truncated_file_fails_at_its_end(void **state)
{
    (void)state;
    char text[sizeof BASE];
    const char *cut = strstr(BASE, "\"radius\": 2") + strlen("\"radius\": 2");
    size_t n = (size_t)(cut - BASE);
    memcpy(text, BASE, n);
    text[n] = '\0';
    uint32_t line = 1, column = 1;
    for (size_t i = 0; i < n; i++) {
        column++;
        if (text[i] == '\n') {
            line++;
            column = 1;
        }
    }
    fm_rig *rig;
    fm_error err;
    assert_int_equal(fm_rig_parse(text, n, "rig.json", NULL, &rig, NULL, NULL, &err), FM_ERR_PARSE);
    assert_int_equal(err.line, line);
    assert_int_equal(err.column, column);
    assert_non_null(strstr(err.message, "found end of file"));
    assert_null(rig);
}

/* One malformed file: BASE with `from` replaced by `to` (from NULL: `to` is the file), the code
 * it fails with, what the message's line:column points at (the first `marker` in the file) and
 * words the message holds. */
typedef struct bad_file {
    const char *from, *to;
    fm_result code;
    const char *marker, *words;
} bad_file;

/* Pieces of BASE the cases replace. */
#define LINEAR                                                                                     \
    "\"kind\": \"linear\", \"origin\": [0, 0, 0], \"target\": [1, 0, 0],\n   \"radius\": 2"
#define MESH                                                                                       \
    " \"mesh\": {\"positions\": [0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0],\n"                           \
    "          \"indices\": [0, 1, 2, 2, 1, 3]},\n"
#define GROUPS "{\"g\": {\"vertices\": [0, 1], \"weights\": [1, 0.5]}}"
#define UNITS " \"action_units\": [\n  {\"name\": \"AU1\", \"channels\": {\"m\": 1}}\n ]"
#define END " ]\n}"
#define AT_M "{\"name\": \"m\""    /* the muscle's '{' */
#define AT_AU "{\"name\": \"AU1\"" /* the action unit's '{' */
#define TRIANGLES "\"indices\": [0, 1, 2, 2, 1, 3]"

static const bad_file BAD_FILES[] = {
    /* the top level */
    {"{\"format\"", "[{\"format\"", FM_ERR_PARSE, "[", "expected an object"},
    {NULL, "", FM_ERR_PARSE, "", "expected an object ('{'), found end of file"},
    {NULL, "{}", FM_ERR_PARSE, "{", "not a rig file: it has no \"format\""},
    {"{\"format\"", "{format", FM_ERR_PARSE, "format", "expected"},
    {"\"format\": \"facemuscle-rig\",", "", FM_ERR_PARSE, "{", "not a rig file"},
    {"\"facemuscle-rig\"", "\"facemuscle-mesh\"", FM_ERR_PARSE, "\"facemuscle-mesh\"",
     "not a rig file: expected \"format\": \"facemuscle-rig\""},
    {"\"facemuscle-rig\"", "7", FM_ERR_PARSE, "7,", "not a rig file"},
    {"\"facemuscle-rig\"",
     "\"facemuscle-rig and much more than the sixty-four bytes it is read into\"", FM_ERR_PARSE,
     "\"facemuscle-rig and", "not a rig file"},
    {"\"version\": 1,", "", FM_ERR_PARSE, "{", "no \"version\" member"},
    {"\"version\": 1", "\"version\": 2", FM_ERR_PARSE, "2,",
     "format version 2 is newer than this library reads (1)"},
    /* A newer file's unknown members do not hide that it is newer. */
    {"\"version\": 1,", "\"version\": 2, \"tendons\": [],", FM_ERR_PARSE, "2,",
     "format version 2 is newer"},
    {"\"version\": 1", "\"version\": 0", FM_ERR_PARSE, "0,", "format version 0 does not exist"},
    {"\"version\": 1", "\"version\": -1", FM_ERR_PARSE, "-1",
     "expected a whole number from 0 to 4294967295, found -1"},
    {"\"version\": 1", "\"version\": 1.5", FM_ERR_PARSE, "1.5", "found 1.5"},
    {"\"version\": 1", "\"version\": 4294967296", FM_ERR_PARSE, "4294967296", "found 4294967296"},
    {"\"version\": 1", "\"version\": \"1\"", FM_ERR_PARSE, "\"1\"", "expected a number"},
    {"\"version\": 1,", "\"version\": 1, \"version\": 1,", FM_ERR_PARSE, "\"version\": 1,\n",
     "member 'version' is given twice in the file"},
    {"\"version\": 1,", "\"version\": 1", FM_ERR_PARSE, "\"mesh\"", "expected ',' or '}'"},
    {"\"version\": 1,", "\"version\": 1, \"muscle\": [],", FM_ERR_PARSE, "\"muscle\"",
     "unknown member 'muscle' in the file (known: format, version, generator, mode, mesh"},
    {"\"version\": 1,", "\"version\": 1, \"generator\": 5,", FM_ERR_PARSE, "5,", "expected"},
    {"\"version\": 1,", "\"version\": 1, \"mode\": \"parallel\",", FM_ERR_PARSE, "\"parallel\"",
     "unknown mode 'parallel' (known: additive, sequential)"},
    {"\"version\": 1,", "\"version\": 1, \"mode\": 1,", FM_ERR_PARSE, "1,\n", "expected"},
    {"\"groups\": {", "\"groups\": {}, \"groups\": {", FM_ERR_PARSE, "\"groups\": {\"g\"",
     "member 'groups' is given twice in the file"},
    {" ]\n}\n", " ]\n}\n[]", FM_ERR_PARSE, "[]", "the end of the file after the rig's object"},
    {MESH, "", FM_ERR_PARSE, "{", "the file has no \"mesh\" member"},

    /* the mesh */
    {"\"mesh\": {\"positions\"", "\"mesh\": {\"normals\": [], \"positions\"", FM_ERR_PARSE,
     "\"normals\"",
     "unknown member 'normals' in mesh (known: obj, positions, polygon_sizes, indices, corner_uvs"},
    {"\"mesh\": {\"positions\"", "\"mesh\": [], \"x-mesh\": {\"positions\"", FM_ERR_PARSE, "[],",
     "expected an object"},
    {"\"positions\": [0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0],\n          ", "", FM_ERR_PARSE,
     "{\"indices\"", "the mesh needs \"positions\" (or \"obj\": a path)"},
    {"1, 1, 0]", "1, 1]", FM_ERR_PARSE, "[0, 0, 0, 1",
     "mesh.positions has 11 numbers, not x, y, z for each vertex"},
    {"[0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0]", "{}", FM_ERR_PARSE, "{}", "expected an array"},
    {"[0, 0, 0, 1,", "[0, \"0\", 0, 1,", FM_ERR_PARSE, "\"0\"", "expected a number"},
    {"0, 1, 1, 0]", "0, 1, 1e39]", FM_ERR_NOT_FINITE, "1e39", "within the float range"},
    {"[0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0]", "[]", FM_ERR_INDEX_RANGE, "0, 1, 2, 2",
     "mesh.indices[0] is vertex 0, but the mesh has 0 vertices"},
    {NULL, "{\"format\": \"facemuscle-rig\", \"version\": 1, \"mesh\": {\"positions\": []}}",
     FM_ERR_NO_VERTICES, "{\"positions\"", "mesh: the mesh has no vertices"},
    {"[0, 1, 2, 2, 1, 3]", "[0, 1, 2, 2, 2, 3]", FM_ERR_DEGENERATE, "2, 2, 3",
     "mesh: polygon 1 has fewer than 3"},
    {"[0, 1, 2, 2, 1, 3]", "[0, 1, 2, 2, 1, 4]", FM_ERR_INDEX_RANGE, "4]",
     "mesh.indices[5] is vertex 4, but the mesh has 4 vertices"},
    {"[0, 1, 2, 2, 1, 3]", "[0, 1, -2, 2, 1, 3]", FM_ERR_PARSE, "-2", "found -2"},
    {"[0, 1, 2, 2, 1, 3]", "[0, 1, 2, 2, 1]", FM_ERR_PARSE, "[0, 1, 2, 2, 1]",
     "not 3 for each triangle"},
    {"[0, 1, 2, 2, 1, 3]", "[0, 1, 2, 2, 1, 3], \"indices\": []", FM_ERR_PARSE, "\"indices\": []",
     "member 'indices' is given twice in mesh"},
    {TRIANGLES, "\"polygon_sizes\": [3, 2], " TRIANGLES, FM_ERR_DEGENERATE, "2], \"indices\"",
     "mesh.polygon_sizes[1] is 2: a polygon has at least 3 corners"},
    {TRIANGLES, "\"polygon_sizes\": [3, 3]", FM_ERR_PARSE, "\"polygon_sizes\"",
     "mesh.polygon_sizes needs mesh.indices"},
    {TRIANGLES, "\"polygon_sizes\": [4, 3], " TRIANGLES, FM_ERR_PARSE, "[0, 1, 2, 2, 1, 3]",
     "mesh.indices has 6 entries, but mesh.polygon_sizes adds up to 7 corners"},
    {TRIANGLES, "\"polygon_sizes\": [3, 3.5], " TRIANGLES, FM_ERR_PARSE, "3.5", "found 3.5"},
    {TRIANGLES, "\"polygon_sizes\": 3, " TRIANGLES, FM_ERR_PARSE, "3, \"indices\"",
     "expected an array"},
    /* A polygon after one of 4 corners is found at its first index. */
    {TRIANGLES, "\"polygon_sizes\": [4, 3], \"indices\": [0, 1, 3, 2, 1, 1, 3]", FM_ERR_DEGENERATE,
     "1, 1, 3]", "mesh: polygon 1 has fewer than 3 distinct"},
    {TRIANGLES, TRIANGLES ", \"corner_uvs\": [0, 0]", FM_ERR_PARSE, "[0, 0]",
     "mesh.corner_uvs has 2 numbers, but the 6 corners need 12 (u, v each)"},
    {TRIANGLES, TRIANGLES ", \"corner_uvs\": [0, 0, 1, 0, 0, 1, 0, 1, 1, 0, 1, 1e39]",
     FM_ERR_NOT_FINITE, "1e39", "within the float range"},
    {"\"mesh\": {\"positions\"", "\"mesh\": {\"obj\": \"a.obj\", \"positions\"", FM_ERR_PARSE,
     "\"positions\"", "a mesh given by \"obj\" has no inline 'positions'"},
    {MESH, " \"mesh\": {\"obj\": 5},\n", FM_ERR_PARSE, "5}", "expected a string"},
    {MESH, " \"mesh\": {\"obj\": \"\"},\n", FM_ERR_PARSE, "\"\"}", "the mesh path is empty"},
    {MESH, " \"mesh\": {\"obj\": \"rig_file_no_such_mesh.obj\"},\n", FM_ERR_IO,
     "\"rig_file_no_such_mesh.obj\"", "cannot read the mesh: rig_file_no_such_mesh.obj"},

    /* groups and landmarks */
    {GROUPS, "[]", FM_ERR_PARSE, "[]", "expected an object"},
    {GROUPS, "{\"g\": [0, 1]}", FM_ERR_PARSE, "[0, 1]}", "expected an object"},
    {"{\"g\":", "{\"\":", FM_ERR_PARSE, "\"\":", "expected a name of 1 to 1023 bytes"},
    {"{\"vertices\": [0, 1], \"weights\": [1, 0.5]}", "{\"weights\": [1, 0.5]}", FM_ERR_PARSE,
     "{\"weights\"", "groups 'g' needs \"vertices\""},
    {"\"weights\"", "\"weight\"", FM_ERR_PARSE, "\"weight\"",
     "unknown member 'weight' in groups 'g' (known: vertices, weights"},
    {"\"vertices\": [0, 1],", "\"vertices\": [0, 1], \"vertices\": [1],", FM_ERR_PARSE,
     "\"vertices\": [1]", "member 'vertices' is given twice in groups 'g'"},
    {"[0, 1], \"weights\"", "[0, 7], \"weights\"", FM_ERR_INDEX_RANGE, "7]",
     "groups 'g' vertices[1] is vertex 7, but the mesh has 4 vertices"},
    {"[0, 1], \"weights\"", "[0, -1], \"weights\"", FM_ERR_PARSE, "-1]", "found -1"},
    {"[0, 1], \"weights\"", "[1, 1], \"weights\"", FM_ERR_INVALID_ARG, "\"g\"",
     "group 'g' lists vertex 1 twice"},
    {"[1, 0.5]", "[1]", FM_ERR_PARSE, "[1]", "groups 'g' has 1 weights for its 2 vertices"},
    {"[1, 0.5]", "[1, 1.5]", FM_ERR_RANGE, "1.5", "groups 'g' weights[1] must be in [0, 1]"},
    {"[1, 0.5]", "[1, -0.25]", FM_ERR_RANGE, "-0.25", "must be in [0, 1] (got -0.25)"},
    {"[1, 0.5]", "[1, \"half\"]", FM_ERR_PARSE, "\"half\"", "expected a number"},
    {"[1, 0.5]", "7", FM_ERR_PARSE, "7}", "expected an array"},
    /* The second of two groups of one name, at its name. */
    {GROUPS, "{\"g\": {\"vertices\": [0]}, \"g\": {\"vertices\": [1]}}", FM_ERR_DUPLICATE_NAME,
     "\"g\": {\"vertices\": [1]", "mesh: groups[0] and groups[1] are both named 'g'"},
    {"\"groups\": {", "\"landmarks\": {\"chin\": 9}, \"groups\": {", FM_ERR_INDEX_RANGE, "9}",
     "landmarks 'chin' is vertex 9, but the mesh has 4 vertices"},
    {"\"groups\": {", "\"landmarks\": {\"chin\": \"9\"}, \"groups\": {", FM_ERR_PARSE, "\"9\"",
     "expected a number"},
    {"\"groups\": {", "\"landmarks\": {\"a\": 0, \"a\": 1}, \"groups\": {", FM_ERR_DUPLICATE_NAME,
     "\"a\": 1", "mesh: landmarks[0] and landmarks[1] are both named 'a'"},
    {"\"groups\": {", "\"landmarks\": [0], \"groups\": {", FM_ERR_PARSE, "[0], \"groups\"",
     "expected an object"},
    {"\"groups\": {", "\"landmarks\": {\"\": 0}, \"groups\": {", FM_ERR_PARSE, "\"\": 0",
     "expected a name of 1 to 1023 bytes"},

    /* muscles: the members every kind has */
    {" \"muscles\": [\n", " \"muscles\": 3, \"x-m\": [\n", FM_ERR_PARSE, "3,", "expected an array"},
    {"  {\"name\": \"m\"", "  7, {\"name\": \"m\"", FM_ERR_PARSE, "7,", "expected an object"},
    {"{\"name\": \"m\", ", "{", FM_ERR_PARSE, "{\"kind\"", "muscles[0] needs a \"name\""},
    {"\"kind\": \"linear\", ", "", FM_ERR_PARSE, AT_M, "muscles[0] 'm' needs a \"kind\""},
    {"\"linear\"", "\"spring\"", FM_ERR_PARSE, "\"spring\"",
     "unknown muscle kind 'spring' in muscles[0] 'm' (known: linear, pinch, sphincter, waters, "
     "rotation, shape)"},
    {"\"linear\"", "1", FM_ERR_PARSE, "1, \"origin\"", "expected a string"},
    {AT_M, "{\"name\": [\"m\"]", FM_ERR_PARSE, "[\"m\"]", "expected a string"},
    {"\"radius\": 2", "\"radius\": \"big\"", FM_ERR_PARSE, "\"big\"", "expected a number"},
    {"\"radius\": 2", "\"radius\": NaN", FM_ERR_PARSE, "NaN", "expected a number"},
    {"\"radius\": 2", "\"radius\": 1e39", FM_ERR_NOT_FINITE, "1e39", "within the float range"},
    {"\"radius\": 2", "\"radius\": -1", FM_ERR_RANGE, AT_M, "muscles[0] 'm': radius must be > 0"},
    {"\"radius\": 2", "\"radious\": 2", FM_ERR_PARSE, "\"radious\"",
     "unknown member 'radious' in muscles[0] 'm' (known: name, kind, origin"},
    {"\"radius\": 2", "\"radius\": 2, \"ra\\u0001d\": 2", FM_ERR_PARSE, "\"ra\\u0001d\"",
     "unknown member 'ra?d' in muscles[0] 'm'"},
    {"\"radius\": 2", "\"radius\": 2, \"\": 1", FM_ERR_PARSE, "\"\": 1",
     "expected a member name of 1 to 1023 bytes in muscles[0] 'm'"},
    {"\"radius\": 2", "\"radius\": 2, \"radius\": 3", FM_ERR_PARSE, "\"radius\": 3",
     "member 'radius' is given twice in muscles[0]"},
    {"\"radius\": 2", "\"radius\": 2, \"gain\": [1, 1, 1]", FM_ERR_PARSE, "\"gain\"",
     "'gain' in muscles[0] 'm', a linear muscle"},
    {"\"origin\": [0, 0, 0]", "\"origin\": [0, 0]", FM_ERR_PARSE, "[0, 0]",
     "muscles[0] 'm' origin needs 3 numbers (got 2)"},
    {"\"origin\": [0, 0, 0]", "\"origin\": [0, \"0\", 0]", FM_ERR_PARSE, "\"0\"",
     "expected a number"},
    {"\"origin\": [0, 0, 0]", "\"origin\": 0", FM_ERR_PARSE, "0, \"target\"", "expected an array"},
    {"\"target\": [1, 0, 0]", "\"target\": [1, 0, 0, 0]", FM_ERR_PARSE, "[1, 0, 0, 0]",
     "muscles[0] 'm' target needs 3 numbers (got 4)"},
    {"\"radius\": 2", "\"radius\": 2, \"weight_group\": \"jaw\"", FM_ERR_NOT_FOUND, "\"jaw\"",
     "muscles[0] 'm': the mesh has no vertex group 'jaw'"},
    {"\"radius\": 2", "\"radius\": 2, \"weight_group\": 5", FM_ERR_PARSE, "5}",
     "expected a string"},
    {"\"radius\": 2", "\"radius\": 2, \"side\": \"middle\"", FM_ERR_PARSE, "\"middle\"",
     "unknown side 'middle' in muscles[0] 'm' (known: both, left, right)"},
    {"\"radius\": 2", "\"radius\": 2, \"side_plane_x\": \"0\"", FM_ERR_PARSE, "\"0\"",
     "expected a number"},
    {"\"radius\": 2", "\"radius\": 2, \"min_activation\": 1, \"max_activation\": 0", FM_ERR_RANGE,
     AT_M, "muscles[0] 'm': "},
    {"\"radius\": 2", "\"radius\": 2, \"box\": 1", FM_ERR_PARSE, "1}", "expected"},
    {"\"radius\": 2", "\"radius\": 2, \"box_min\": [0, 0, 0]", FM_ERR_PARSE, "\"box_min\"",
     "muscles[0] 'm': box_min is given, but \"box\" is not true"},
    {"\"radius\": 2", "\"radius\": 2, \"box\": false, \"box_max\": [1, 1, 1]", FM_ERR_PARSE,
     "\"box_max\"", "muscles[0] 'm': box_max is given, but \"box\" is not true"},
    {"\"radius\": 2", "\"radius\": 2, \"box\": true, \"box_min\": [0, 0, 0]", FM_ERR_PARSE,
     "\"box\"", "muscles[0] 'm': \"box\": true needs box_min and box_max"},
    {"\"radius\": 2", "\"radius\": 2, \"box\": true, \"box_max\": [0, 0, 0]", FM_ERR_PARSE,
     "\"box\"", "muscles[0] 'm': \"box\": true needs box_min and box_max"},
    {"\"radius\": 2",
     "\"radius\": 2, \"box\": true, \"box_min\": [1, 1, 1], \"box_max\": [0, 0, 0]", FM_ERR_RANGE,
     AT_M, "muscles[0] 'm': "},
    {AT_M, "{\"name\": \"\"", FM_ERR_INVALID_ARG, "{\"name\": \"\"", "muscles[0]"},
    /* The second of two muscles of one name, at its '{'. */
    {"   \"radius\": 2}\n",
     "   \"radius\": 2},\n  {\"name\": \"m\", \"kind\": \"pinch\", \"radius\": 1}\n",
     FM_ERR_DUPLICATE_NAME, "{\"name\": \"m\", \"kind\": \"pinch\"",
     "muscles[0] and muscles[1] are both named 'm'"},

    /* muscles: each kind's own members */
    {LINEAR, "\"kind\": \"pinch\", \"radius\": 0", FM_ERR_RANGE, AT_M,
     "muscles[0] 'm': radius must be > 0"},
    {LINEAR, "\"kind\": \"pinch\", \"radius\": 1, \"gain\": [1, 1, 1]", FM_ERR_PARSE, "\"gain\"",
     "'gain' in muscles[0] 'm', a pinch muscle (known: name, kind, origin, target, radius, "
     "weight_group"},
    {LINEAR, "\"kind\": \"sphincter\", \"radius\": 1, \"gain\": [1, 1]", FM_ERR_PARSE, "[1, 1]",
     "muscles[0] 'm' gain needs 3 numbers (got 2)"},
    {LINEAR, "\"kind\": \"sphincter\", \"radius\": 1, \"gain_axes\": [1, 0, 0, 0, 1, 0, 0, 0]",
     FM_ERR_PARSE, "[1, 0, 0, 0, 1", "gain_axes needs 9 numbers (got 8)"},
    {LINEAR, "\"kind\": \"sphincter\", \"radius\": 1, \"fall_end\": 1", FM_ERR_PARSE,
     "\"fall_end\"", "'fall_end' in muscles[0] 'm', a sphincter muscle"},
    {LINEAR, "\"kind\": \"waters\", \"radius\": 1", FM_ERR_PARSE, "\"radius\"",
     "'radius' in muscles[0] 'm', a waters muscle"},
    {LINEAR, "\"kind\": \"waters\", \"zone_degrees\": \"wide\"", FM_ERR_PARSE, "\"wide\"",
     "expected a number"},
    {LINEAR, "\"kind\": \"waters\", \"target\": [1, 0, 0], \"fall_start\": 0.5, \"fall_end\": 0.25",
     FM_ERR_RANGE, AT_M, "muscles[0] 'm': "},
    {LINEAR, "\"kind\": \"rotation\", \"radius\": 1, \"target\": [1, 0, 0]", FM_ERR_PARSE,
     "\"target\"", "'target' in muscles[0] 'm', a rotation muscle"},
    {LINEAR, "\"kind\": \"rotation\", \"radius\": 1, \"pivot\": [0, 0]", FM_ERR_PARSE, "[0, 0]",
     "muscles[0] 'm' pivot needs 3 numbers (got 2)"},
    {LINEAR, "\"kind\": \"rotation\", \"radius\": 1, \"angle_per_unit\": 1e39", FM_ERR_NOT_FINITE,
     "1e39", "within the float range"},
    {LINEAR, "\"kind\": \"rotation\", \"radius\": 1, \"axis\": [0, 0, 0]", FM_ERR_RANGE, AT_M,
     "muscles[0] 'm': axis must not be zero"},
    {LINEAR, "\"kind\": \"shape\", \"origin\": [0, 0, 0]", FM_ERR_PARSE, "\"origin\"",
     "'origin' in muscles[0] 'm', a shape muscle"},
    {LINEAR, "\"kind\": \"shape\", \"shape_vertices\": [0, 1]", FM_ERR_PARSE, "\"shape_vertices\"",
     "muscles[0] 'm': shape_vertices and shape_offsets go together"},
    {LINEAR, "\"kind\": \"shape\", \"shape_offsets\": [0, 0, 0]", FM_ERR_PARSE, "\"shape_offsets\"",
     "muscles[0] 'm': shape_vertices and shape_offsets go together"},
    {LINEAR, "\"kind\": \"shape\", \"shape_vertices\": [0, 1], \"shape_offsets\": [0, 0, 0]",
     FM_ERR_PARSE, "\"shape_offsets\"",
     "muscles[0] 'm': shape_offsets needs 3 numbers a vertex, 6 for 2 vertices (got 3)"},
    {LINEAR, "\"kind\": \"shape\", \"shape_vertices\": 0, \"shape_offsets\": []", FM_ERR_PARSE,
     "0, \"shape_offsets\"", "expected an array"},
    {LINEAR, "\"kind\": \"shape\", \"shape_vertices\": [4294967296], \"shape_offsets\": [0, 0, 0]",
     FM_ERR_PARSE, "4294967296", "found 4294967296"},
    {LINEAR, "\"kind\": \"shape\", \"shape_vertices\": [0], \"shape_offsets\": [0, 0, 1e39]",
     FM_ERR_NOT_FINITE, "1e39", "within the float range"},
    {LINEAR,
     "\"kind\": \"shape\", \"shape_vertices\": [0, 9], \"shape_offsets\": [0, 0, 0, 0, 0, 0]",
     FM_ERR_INDEX_RANGE, AT_M, "muscles[0] 'm': "},
    {LINEAR,
     "\"kind\": \"shape\", \"shape_vertices\": [1, 1], \"shape_offsets\": [0, 0, 0, 0, 0, 0]",
     FM_ERR_INDEX_RANGE, AT_M, "muscles[0] 'm': shape_vertices[0] and shape_vertices[1] are both"},

    /* action units */
    {UNITS, " \"action_units\": 5", FM_ERR_PARSE, "5\n}", "expected an array"},
    {"  {\"name\": \"AU1\"", "  3, {\"name\": \"AU1\"", FM_ERR_PARSE, "3, {", "expected an object"},
    {"{\"name\": \"AU1\", ", "{", FM_ERR_PARSE, "{\"channels\"",
     "action_units[0] needs a \"name\""},
    {"\"AU1\"", "\"\"", FM_ERR_INVALID_ARG, "{\"name\": \"\"", "needs a non-empty name"},
    {"\"AU1\"", "1", FM_ERR_PARSE, "1, \"channels\"", "expected a string"},
    {"\"channels\"", "\"number\": -1, \"channels\"", FM_ERR_PARSE, "-1", "found -1"},
    {"\"channels\"", "\"number\": 4294967296, \"channels\"", FM_ERR_PARSE, "4294967296",
     "expected a whole number from 0 to 4294967295"},
    {"\"channels\"", "\"number\": \"12\", \"channels\"", FM_ERR_PARSE, "\"12\"",
     "expected a number"},
    {"\"channels\"", "\"side\": \"top\", \"channels\"", FM_ERR_PARSE, "\"top\"",
     "unknown side 'top' in action_units[0] (known: both, left, right)"},
    {"\"channels\"", "\"description\": 5, \"channels\"", FM_ERR_PARSE, "5,", "expected a string"},
    {"\"channels\"", "\"chanels\": {}, \"channels\"", FM_ERR_PARSE, "\"chanels\"",
     "unknown member 'chanels' in action_units[0] (known: name, number, side, description, "
     "channels"},
    {"\"channels\"", "\"name\": \"AU2\", \"channels\"", FM_ERR_PARSE, "\"name\": \"AU2\"",
     "member 'name' is given twice in action_units[0]"},
    {"{\"m\": 1}", "[\"m\"]", FM_ERR_PARSE, "[\"m\"]", "expected an object"},
    {"{\"m\": 1}", "{\"m\": \"1\"}", FM_ERR_PARSE, "\"1\"", "expected a number"},
    {"{\"m\": 1}", "{\"\": 1}", FM_ERR_PARSE, "\"\": 1", "expected a name of 1 to 1023 bytes"},
    {"{\"m\": 1}", "{\"nope\": 1}", FM_ERR_NOT_FOUND, AT_AU,
     "action_units[0] 'AU1': the layer has no muscle 'nope'"},
    {"{\"m\": 1}", "{\"m\": 1, \"m\": 0.5}", FM_ERR_DUPLICATE_NAME, AT_AU,
     "action_units[0] 'AU1': muscle 'm' is listed twice"},
    {"{\"m\": 1}", "{}", FM_ERR_INVALID_ARG, AT_AU, "needs muscles and weights"},
    {", \"channels\": {\"m\": 1}", "", FM_ERR_INVALID_ARG, AT_AU, "needs muscles and weights"},
    {"{\"m\": 1}", "{\"m\": 1e30}", FM_ERR_RANGE, AT_AU, "the weight of 'm' must be within"},
    /* The second of two units of one name, at its '{'. */
    {"{\"m\": 1}}\n", "{\"m\": 1}},\n  {\"name\": \"AU1\", \"channels\": {\"m\": 2}}\n",
     FM_ERR_DUPLICATE_NAME, "{\"name\": \"AU1\", \"channels\": {\"m\": 2}",
     "action_units[0] and [1] are both named 'AU1'"},

    /* expressions and visemes */
    {END, " ],\n \"expressions\": []\n}", FM_ERR_PARSE, "[]\n}", "expected an object"},
    {END, " ],\n \"expressions\": {\"smile\": 1}\n}", FM_ERR_PARSE, "1}\n}", "expected an object"},
    {END, " ],\n \"expressions\": {\"\": {}}\n}", FM_ERR_PARSE, "\"\": {}",
     "expected a name of 1 to 1023 bytes"},
    {END, " ],\n \"expressions\": {\"smile\": {\"AU1\": \"1\"}}\n}", FM_ERR_PARSE, "\"1\"",
     "expected a number"},
    {END, " ],\n \"expressions\": {\"smile\": {\"AU1\": 1e39}}\n}", FM_ERR_NOT_FINITE, "1e39",
     "within the float range"},
    {END, " ],\n \"expressions\": {\"smile\": {\"AU12\": 1}}\n}", FM_ERR_NOT_FOUND, "\"smile\"",
     "expressions 'smile': the rig has no action unit 'AU12'"},
    {END, " ],\n \"expressions\": {\"smile\": {}, \"smile\": {\"AU1\": 1}}\n}",
     FM_ERR_DUPLICATE_NAME, "\"smile\": {\"AU1\"", "'smile'"},
    {END, " ],\n \"expressions\": {\"smile\": {\"AU1\": 1, \"AU1\": 0.5}}\n}",
     FM_ERR_DUPLICATE_NAME, "\"smile\"", "expressions 'smile'"},
    {END, " ],\n \"visemes\": [\"PP\"]\n}", FM_ERR_PARSE, "[\"PP\"]", "expected an object"},
    {END, " ],\n \"visemes\": {\"PQ\": {}}\n}", FM_ERR_PARSE, "\"PQ\"",
     "unknown viseme 'PQ' (known: sil, PP,"},
    {END, " ],\n \"visemes\": {\"PP\": {}, \"PP\": {}}\n}", FM_ERR_PARSE, "\"PP\": {}}",
     "viseme 'PP' is given twice"},
    {END, " ],\n \"visemes\": {\"PP\": {\"AU1\": 2}}\n}", FM_ERR_RANGE, "\"PP\"", "viseme 'PP'"},
    {END, " ],\n \"visemes\": {\"PP\": {\"AU9\": 1}}\n}", FM_ERR_NOT_FOUND, "\"PP\"",
     "viseme 'PP'"},
    /* Visemes left out take the default ones, which need the default rig's units. */
    {END, " ],\n \"visemes\": {\"PP\": {\"AU1\": 0.5}}\n}", FM_ERR_NOT_FOUND, "{\"PP\"", "viseme"},
    {END, END, FM_ERR_NOT_FOUND, "{",
     "the file has no visemes, and the default ones do not fit its rig"},

    /* the text rules: UTF-8 throughout, ignored members too; no lone surrogate, no NUL */
    {AT_M, "{\"name\": \"m\xE9\"", FM_ERR_PARSE, "\xE9", "expected UTF-8 text, found byte 0xe9"},
    {"\"radius\": 2", "\"radius\": 2, \"x-note\": \"caf\xE9\"", FM_ERR_PARSE, "\xE9",
     "expected UTF-8 text, found byte 0xe9"},
    {"\"radius\": 2", "\"radius\": 2, \"x-note\": [\"caf\xE9\"]", FM_ERR_PARSE, "\xE9",
     "expected UTF-8 text, found byte 0xe9"},
    {"{\"g\":", "{\"g\xC0\xAF\":", FM_ERR_PARSE, "\xC0", "found byte 0xc0"},
    {"{\"g\":", "{\"g\xED\xA0\x80\":", FM_ERR_PARSE, "\xED", "found byte 0xed"},
    {"\"AU1\"", "\"AU\xF4\x90\x80\x80\"", FM_ERR_PARSE, "\xF4", "found byte 0xf4"},
    {"\"AU1\"", "\"AU\xE2\x82\"", FM_ERR_PARSE, "\xE2", "found byte 0xe2"},
    {"\"version\": 1,", "\"version\": 1, \xC3\xA9", FM_ERR_PARSE, "\xC3", "expected"},
    {AT_M, "{\"name\": \"m\\ud800\"", FM_ERR_PARSE, "\\ud800",
     "the low half of a surrogate pair (not a lone high one)"},
    {AT_M, "{\"name\": \"m\\ud800\\u0041\"", FM_ERR_PARSE, "\\ud800",
     "the low half of a surrogate pair"},
    {AT_M, "{\"name\": \"m\\udc00\"", FM_ERR_PARSE, "\\udc00",
     "a code point (not a lone low surrogate)"},
    {AT_M, "{\"name\": \"m\\u0000\"", FM_ERR_PARSE, "\\u0000", "a character other than NUL"},
    {AT_M, "{\"name\": \"m\\x\"", FM_ERR_PARSE, "\\x", "an escape"},
    {AT_M, "{\"name\": \"m\tn\"", FM_ERR_PARSE, "\tn", "control bytes must be escaped"},
};

static void malformed_files_say_what_and_where(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof BAD_FILES / sizeof BAD_FILES[0]; i++) {
        const bad_file *c = &BAD_FILES[i];
        const char *text = base_with(c->from, c->to);
        expect_failure(text, c->code, c->marker, c->words);
    }
    /* Visemes the file gives are checked also when the caller does not ask for them. */
    const char *t = base_with(END, " ],\n \"visemes\": {\"PP\": {\"AU9\": 1}}\n}");
    fm_rig *rig;
    fm_error err;
    assert_int_equal(fm_rig_parse(t, strlen(t), "rig.json", NULL, &rig, NULL, NULL, &err),
                     FM_ERR_NOT_FOUND);
    assert_null(rig);
}

/* Names are 1 to 1023 bytes: 1023 read, 1024 fail where they stop fitting (a string value),
 * or as a name of no length (a member name). */
static void names_are_at_most_1023_bytes(void **state)
{
    (void)state;
    char name[1025], to[1200];
    memset(name, 'a', 1023);
    name[1023] = '\0';
    snprintf(to, sizeof to, "\"%s\"", name);
    const char *t = base_with("\"AU1\"", to);
    loaded l = parse_ok(t, strlen(t), 0, 0);
    close_loaded(&l);
    snprintf(to, sizeof to, "{\"%s\":", name);
    t = base_with("{\"g\":", to);
    l = parse_ok(t, strlen(t), 0, 0);
    close_loaded(&l);

    /* One byte more ('b', so that the place is found). */
    snprintf(to, sizeof to, "{\"name\": \"%sb\"", name);
    expect_failure(base_with(AT_M, to), FM_ERR_PARSE, "b\"", "expected a shorter string");
    snprintf(to, sizeof to, "\"%sb\"", name);
    expect_failure(base_with("\"AU1\"", to), FM_ERR_PARSE, "b\"", "expected a shorter string");
    snprintf(to, sizeof to, "{\"%sb\":", name);
    expect_failure(base_with("{\"g\":", to), FM_ERR_PARSE, "\"aaa",
                   "expected a name of 1 to 1023 bytes");
    snprintf(to, sizeof to, "{\"m\": 1, \"%sb\": 1}", name);
    expect_failure(base_with("{\"m\": 1}", to), FM_ERR_PARSE, "\"aaa",
                   "expected a name of 1 to 1023 bytes");
    /* A member name of a fixed form, an x- one too. */
    snprintf(to, sizeof to, "\"radius\": 2, \"%sb\": 1", name);
    expect_failure(base_with("\"radius\": 2", to), FM_ERR_PARSE, "\"aaa",
                   "a member name of 1 to 1023 bytes");
    /* At the top level, only once the version is known to be readable. */
    snprintf(to, sizeof to, "\"version\": 2, \"%sb\": 1,", name);
    expect_failure(base_with("\"version\": 1,", to), FM_ERR_PARSE, "2,",
                   "format version 2 is newer");
    snprintf(to, sizeof to, "\"version\": 1, \"%sb\": 1,", name);
    expect_failure(base_with("\"version\": 1,", to), FM_ERR_PARSE, "\"aaa",
                   "expected a member name of 1 to 1023 bytes in the file");
    name[0] = 'x';
    name[1] = '-';
    snprintf(to, sizeof to, "\"radius\": 2, \"%sb\": 1", name);
    expect_failure(base_with("\"radius\": 2", to), FM_ERR_PARSE, "\"x-aa",
                   "a member name of 1 to 1023 bytes");
}

/* n copies of `item` joined by ", ", between open and close, into buf. */
static void repeat(char *buf, size_t size, const char *open, const char *item, int n,
                   const char *close)
{
    size_t used = (size_t)snprintf(buf, size, "%s", open);
    for (int i = 0; i < n; i++)
        used += (size_t)snprintf(buf + used, size - used, i ? ", %s" : "%s", item);
    used += (size_t)snprintf(buf + used, size - used, "%s", close);
    assert_true(used < size);
}

/* More muscles, action units or expressions than a rig takes fail at their list, before any is
 * read; so does nesting deeper than the JSON reader goes. */
static void too_many_and_too_deep(void **state)
{
    (void)state;
    static char to[40000];
    repeat(to, sizeof to, " \"muscles\": [", "{}", 4097, "], \"x-m\": [\n");
    expect_failure(base_with(" \"muscles\": [\n", to), FM_ERR_TOO_LARGE, "[{}",
                   "4097 muscles (at most 4096)");
    repeat(to, sizeof to, " \"action_units\": [", "{}", 4097, "]");
    expect_failure(base_with(UNITS, to), FM_ERR_TOO_LARGE, "[{}",
                   "4097 action units (at most 4096)");
    /* The count comes first: the names need not even differ. */
    repeat(to, sizeof to, " ],\n \"expressions\": {", "\"e\": {}", 4097, "}\n}");
    expect_failure(base_with(END, to), FM_ERR_TOO_LARGE, "{\"e\"",
                   "4097 expressions (at most 4096)");

    /* The top object, the muscles, a muscle and 61 arrays are 64 levels; the 62nd array is
     * one too many, found where its bracket is (the first of the last nine). */
    char deep[200];
    repeat(deep, sizeof deep, "\"radius\": 2, \"x-deep\": ", "", 0, "");
    size_t n = strlen(deep);
    for (int i = 0; i < 70; i++)
        deep[n++] = '[';
    for (int i = 0; i < 70; i++)
        deep[n++] = ']';
    deep[n] = '\0';
    expect_failure(base_with("\"radius\": 2", deep), FM_ERR_PARSE, "[[[[[[[[[]",
                   "less deeply nested values");
    deep[strlen("\"radius\": 2, \"x-deep\": ") + 61] = '\0'; /* 61 opened */
    char ok[400];
    snprintf(ok, sizeof ok, "%s%.61s", deep,
             "]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]");
    const char *t = base_with("\"radius\": 2", ok);
    loaded l = parse_ok(t, strlen(t), 0, 0);
    close_loaded(&l);
}

/* A leading UTF-8 byte order mark is skipped, and line 1's columns count from after it; one
 * anywhere else is text that is no JSON. */
static void a_byte_order_mark_is_skipped(void **state)
{
    (void)state;
    static char text[sizeof BASE + 64];
    snprintf(text, sizeof text, "\xEF\xBB\xBF%s", BASE);
    loaded l = parse_ok(text, strlen(text), 0, 0);
    close_loaded(&l);
    const char *bad = base_with("\"version\": 1", "\"version\": 2");
    uint32_t line, column;
    place_of(bad, "2,", &line, &column); /* in the text without the mark */
    join(text, sizeof text, "\xEF\xBB\xBF", bad);
    fm_error err;
    expect_failure_at(text, strlen(text), FM_ERR_PARSE, line, column, "format version 2", &err);
    /* A second mark, or one after white space, is not skipped. */
    snprintf(text, sizeof text, "\xEF\xBB\xBF\xEF\xBB\xBF%s", BASE);
    expect_failure_at(text, strlen(text), FM_ERR_PARSE, 1, 1, "expected an object", &err);
    snprintf(text, sizeof text, " \xEF\xBB\xBF%s", BASE);
    expect_failure_at(text, strlen(text), FM_ERR_PARSE, 1, 2, "expected an object", &err);
    /* Well-formed characters are names, escaped (a surrogate pair among them) or not. */
    char named[sizeof text];
    join(named, sizeof named, "", base_with(AT_M, "{\"name\": \"m\xC3\xA9\xF0\x9F\x98\x80\""));
    const char *channel = strstr(named, "{\"m\": 1}");
    assert_non_null(channel);
    snprintf(text, sizeof text, "%.*s{\"m\\u00e9\\ud83d\\ude00\": 1}%s", (int)(channel - named),
             named, channel + strlen("{\"m\": 1}"));
    l = parse_ok(text, strlen(text), 0, 0);
    uint32_t m;
    assert_int_equal(
        fm_muscles_find(fm_test_rig_info(l.rig).muscles, "m\xC3\xA9\xF0\x9F\x98\x80", &m), FM_OK);
    close_loaded(&l);
}

/* Writes size bytes of text to path. */
static void put_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    assert_int_equal(fwrite(text, 1, strlen(text), f), strlen(text));
    assert_int_equal(fclose(f), 0);
}

/* Loading text saved at path (with d, which may be NULL) fails with code at the place of
 * `marker`, with `words` in the message and no rig. */
static void expect_load_failure(const char *path, const char *text, const fm_rig_file_desc *d,
                                fm_result code, const char *marker, const char *words)
{
    put_file(path, text);
    uint32_t line, column;
    place_of(text, marker, &line, &column);
    char where[64];
    snprintf(where, sizeof where, ":%u:%u: ", (unsigned)line, (unsigned)column);
    fm_rig *rig = (fm_rig *)(uintptr_t)1;
    fm_error err;
    fm_result r = fm_rig_load(path, d, &rig, NULL, NULL, &err);
    const char *after_path =
        strncmp(err.message, path, strlen(path)) == 0 ? err.message + strlen(path) : err.message;
    if (r != code || strncmp(after_path, where, strlen(where)) != 0 || !strstr(err.message, words))
        fail_msg("expected %s at %s with \"%s\", got %s: %s", fm_result_string(code), where, words,
                 fm_result_string(r), err.message);
    assert_null(rig);
}

/* A rig file naming an OBJ file: an absolute path, a path too long, an OBJ past the size limit;
 * the OBJ's own groups stay, but those the rig file gives again. */
#define OBJ_TEXT "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\ng h\nf 1 2 3\ng g\nf 3 2 4\n"
static void mesh_paths_of_a_rig_file(void **state)
{
    (void)state;
    put_file(FM_TEST_OUT_DIR "/rig_file_groups.obj", OBJ_TEXT);
    char text[8192];
    /* The file's group g (vertices 0 and 1) replaces the OBJ's g (1, 2 and 3); h stays. */
    join(text, sizeof text, "",
         base_with(MESH, " \"mesh\": {\"obj\": \"rig_file_groups.obj\"},\n"));
    put_file(FM_TEST_OUT_DIR "/rig_file_groups.json", text);
    loaded l = {NULL, NULL, NULL};
    fm_error err;
    if (fm_rig_load(FM_TEST_OUT_DIR "/rig_file_groups.json", NULL, &l.rig, NULL, NULL, &err) !=
        FM_OK)
        fail_msg("%s", err.message);
    const fm_mesh *mesh = fm_test_rig_info(l.rig).mesh;
    fm_mesh_info mi = fm_test_mesh_info(mesh);
    assert_int_equal(mi.group_count, 2);
    uint32_t g;
    assert_int_equal(fm_mesh_find_group(mesh, "g", &g), FM_OK);
    fm_vertex_group_desc gd = fm_test_group_at(mesh, g);
    assert_int_equal(gd.count, 2);
    assert_int_equal(fm_mesh_find_group(mesh, "h", &g), FM_OK);
    assert_int_equal(fm_test_group_at(mesh, g).count, 3);
    close_loaded(&l);

    /* An absolute path is taken as it is. */
    join(text, sizeof text, "",
         base_with(MESH, " \"mesh\": {\"obj\": \"" FM_TEST_OUT_DIR "/rig_file_groups.obj\"},\n"));
    put_file(FM_TEST_OUT_DIR "/rig_file_absolute.json", text);
    if (fm_rig_load(FM_TEST_OUT_DIR "/rig_file_absolute.json", NULL, &l.rig, NULL, NULL, &err) !=
        FM_OK)
        fail_msg("%s", err.message);
    close_loaded(&l);

    /* Two groups of one name over an OBJ with groups of its own: the second, at its name
     * (the OBJ's h comes first in the mesh's list, so the file's indices are not the mesh's). */
    join(text, sizeof text, "",
         base_with(MESH " \"groups\": " GROUPS,
                   " \"mesh\": {\"obj\": \"rig_file_groups.obj\"},\n"
                   " \"groups\": {\"g\": {\"vertices\": [0]}, \"g\": {\"vertices\": [1]},\n"
                   "   \"q\": {\"vertices\": [1]}}"));
    expect_load_failure(FM_TEST_OUT_DIR "/rig_file_twice.json", text, NULL, FM_ERR_DUPLICATE_NAME,
                        "\"g\": {\"vertices\": [1]", "groups[1] and groups[2] are both named 'g'");

    /* The OBJ file is held to max_file_bytes too: the rig file fits, the OBJ does not. */
    static char big_obj[1024];
    snprintf(big_obj, sizeof big_obj, "%s# %0500d\n", OBJ_TEXT, 0);
    put_file(FM_TEST_OUT_DIR "/rig_file_big.obj", big_obj);
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.max_file_bytes = strlen(big_obj) - 1;
    snprintf(text, sizeof text,
             "{\"format\": \"facemuscle-rig\", \"version\": 1,\n"
             " \"mesh\": {\"obj\": \"rig_file_big.obj\"}}");
    assert_true(strlen(text) <= d.max_file_bytes);
    expect_load_failure(FM_TEST_OUT_DIR "/rig_file_small.json", text, &d, FM_ERR_TOO_LARGE,
                        "\"rig_file_big.obj\"", "cannot read the mesh: ");
    d.max_file_bytes = strlen(big_obj);
    if (fm_rig_load(FM_TEST_OUT_DIR "/rig_file_small.json", &d, &l.rig, NULL, NULL, &err) != FM_OK)
        fail_msg("%s", err.message);
    close_loaded(&l);
    /* And the rig file itself. */
    d.max_file_bytes = strlen(text) - 1;
    assert_int_equal(
        fm_rig_load(FM_TEST_OUT_DIR "/rig_file_small.json", &d, &l.rig, NULL, NULL, &err),
        FM_ERR_TOO_LARGE);
    assert_null(l.rig);

    /* A mesh path that, joined to the rig file's folder, passes 4095 bytes. */
    static char long_path[4200], long_text[4400];
    memset(long_path, 'p', 4090);
    long_path[4090] = '\0';
    snprintf(long_text, sizeof long_text,
             "{\"format\": \"facemuscle-rig\", \"version\": 1,\n \"mesh\": {\"obj\": \"%s\"}}",
             long_path);
    expect_load_failure(FM_TEST_OUT_DIR "/rig_file_long.json", long_text, NULL, FM_ERR_TOO_LARGE,
                        "\"ppp", "the mesh path is too long");
}

/* The files themselves: a folder, a path too long for its folder, a bad desc. */
static void loading_and_saving_refuse_what_they_cannot_do(void **state)
{
    (void)state;
    fm_rig *rig = (fm_rig *)(uintptr_t)1;
    fm_error err;
    assert_int_equal(fm_rig_load(FM_TEST_OUT_DIR, NULL, &rig, NULL, NULL, &err), FM_ERR_IO);
    assert_null(rig);
    assert_non_null(strstr(err.message, "is a directory"));
    static char long_path[5000];
    memset(long_path, 'd', sizeof long_path - 6);
    memcpy(long_path + sizeof long_path - 6, "/x.js", 6);
    assert_int_equal(fm_rig_load(long_path, NULL, &rig, NULL, NULL, &err), FM_ERR_TOO_LARGE);
    assert_non_null(strstr(err.message, "fm_rig_load: the path is too long"));
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.flags = 1;
    rig = (fm_rig *)(uintptr_t)1;
    assert_int_equal(
        fm_rig_load(FM_TEST_OUT_DIR "/rig_file_groups.json", &d, &rig, NULL, NULL, &err),
        FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "fm_rig_load: desc->flags must be 0"));

    loaded a = parse_ok(BASE, sizeof BASE - 1, 0, 0);
    remove(FM_TEST_OUT_DIR "/rig_file_flags.json");
    assert_int_equal(
        fm_rig_save(a.rig, NULL, NULL, &d, FM_TEST_OUT_DIR "/rig_file_flags.json", &err),
        FM_ERR_INVALID_ARG);
    assert_null(fopen(FM_TEST_OUT_DIR "/rig_file_flags.json", "rb"));
    fm_rig_file_desc_default(&d);
    d.mesh_path = "";
    sink s = {NULL, 0, 0, -1};
    assert_int_equal(fm_rig_write(a.rig, NULL, NULL, &d, to_sink, &s, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_rig_write: desc->mesh_path is empty"));
    assert_int_equal(s.size, 0);
    fm_rig_file_desc_default(NULL); /* does nothing */
    close_loaded(&a);
}

/* A mesh of triangles without UVs, and one of loose points, round trip too. */
static void triangles_and_points_round_trip(void **state)
{
    (void)state;
    loaded a = parse_ok(BASE, sizeof BASE - 1, 0, 0), b;
    round_trip(&a, &b);
    close_loaded(&b);
    close_loaded(&a);
    const char *points =
        "{\"format\": \"facemuscle-rig\", \"version\": 1, \"mode\": \"sequential\","
        " \"mesh\": {\"positions\": [0, 0, 0, 1, 0, 0]},"
        " \"muscles\": [{\"name\": \"m\", \"kind\": \"linear\", \"radius\": 2,"
        " \"target\": [1, 0, 0]}],"
        " \"action_units\": [{\"name\": \"AU1\", \"channels\": {\"m\": 1}}]}";
    a = parse_ok(points, strlen(points), 0, 0);
    round_trip(&a, &b);
    assert_int_equal(fm_test_mesh_info(fm_test_rig_info(b.rig).mesh).polygon_count, 0);
    close_loaded(&b);
    close_loaded(&a);
}

typedef struct counting_sink {
    int calls, fail_at; /* fail_at: the call that fails (from 1), 0: none */
} counting_sink;

static int32_t count_calls(void *user, const void *data, size_t size)
{
    (void)data;
    (void)size;
    counting_sink *c = user;
    return ++c->calls == c->fail_at;
}

/* A write callback that fails at its n-th call, for every n the text takes: FM_ERR_IO, and no
 * call after the failed one. */
static void a_write_failing_at_any_call_fails_the_write(void **state)
{
    (void)state;
    kinds_rig k;
    kinds_open(&k, FM_COMBINE_ADDITIVE);
    counting_sink all = {0, 0};
    fm_error err;
    assert_int_equal(fm_rig_write(k.l.rig, k.l.ex, k.l.ph, NULL, count_calls, &all, &err), FM_OK);
    assert_true(all.calls >= 3); /* the text is several times the 4 KiB buffer */
    for (int n = 1; n <= all.calls; n++) {
        counting_sink c = {0, n};
        assert_int_equal(fm_rig_write(k.l.rig, k.l.ex, k.l.ph, NULL, count_calls, &c, &err),
                         FM_ERR_IO);
        assert_int_equal(c.calls, n);
        assert_non_null(strstr(err.message, "fm_rig_write: the write callback reported an error"));
    }
    kinds_close(&k);
}

static void bad_arguments_are_refused(void **state)
{
    (void)state;
    fm_rig *rig = (fm_rig *)(uintptr_t)1;
    fm_error err;
    assert_int_equal(fm_rig_parse(BASE, sizeof BASE, "x", NULL, NULL, NULL, NULL, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_parse(NULL, 5, "x", NULL, &rig, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_int_equal(fm_rig_load(NULL, NULL, &rig, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.flags = 4;
    assert_int_equal(fm_rig_parse(BASE, sizeof BASE - 1, "x", &d, &rig, NULL, NULL, &err),
                     FM_ERR_INVALID_ARG);
    /* The parse of NULL, 0 is an empty file: not a rig file. */
    assert_int_equal(fm_rig_parse(NULL, 0, NULL, NULL, &rig, NULL, NULL, &err), FM_ERR_PARSE);
    assert_non_null(strstr(err.message, "<memory>:1:1: "));

    loaded a = parse_ok(BASE, sizeof BASE - 1, 0, 0);
    loaded other = default_loaded(1, FM_COMBINE_ADDITIVE);
    sink s = {NULL, 0, 0, -1};
    assert_int_equal(fm_rig_write(NULL, NULL, NULL, NULL, to_sink, &s, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_write(a.rig, other.ex, NULL, NULL, to_sink, &s, &err),
                     FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "another rig"));
    assert_int_equal(fm_rig_write(a.rig, NULL, other.ph, NULL, to_sink, &s, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_write(a.rig, NULL, NULL, NULL, NULL, &s, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_write(a.rig, NULL, NULL, &d, to_sink, &s, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_save(a.rig, NULL, NULL, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(s.size, 0);
    /* A sink that fails part way: FM_ERR_IO. */
    sink failing = {NULL, 0, 0, 0};
    assert_int_equal(fm_rig_write(other.rig, other.ex, other.ph, NULL, to_sink, &failing, &err),
                     FM_ERR_IO);
    failing.fail_after = 3;
    assert_int_equal(fm_rig_write(other.rig, other.ex, other.ph, NULL, to_sink, &failing, &err),
                     FM_ERR_IO);
    free(failing.data);
    close_loaded(&other);
    close_loaded(&a);
}

/* ---- allocation failures ------------------------------------------------------------------- */

typedef struct parse_ctx {
    const char *text;
    size_t size;
} parse_ctx;

static fm_result make_parsed(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    parse_ctx *c = ctx;
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_phonemes *ph = (fm_phonemes *)(uintptr_t)1;
    fm_result r = fm_rig_parse(c->text, c->size, "rig.json", &d, &rig, NULL, &ph, err);
    if (r == FM_OK)
        fm_phonemes_destroy(ph);
    else
        assert_null(ph);
    *made = rig;
    return r;
}

static void allocation_failures_leave_nothing(void **state)
{
    (void)state;
    const char *text = base_with(" ]\n}", " ],\n \"visemes\": {\"PP\": {\"AU1\": 0.5}, \"sil\": {},"
                                          " \"FF\": {}, \"TH\": {}, \"DD\": {}, \"kk\": {},"
                                          " \"CH\": {}, \"SS\": {}, \"nn\": {}, \"RR\": {},"
                                          " \"aa\": {}, \"E\": {}, \"ih\": {}, \"oh\": {},"
                                          " \"ou\": {}}\n}");
    parse_ctx c = {text, strlen(text)};
    fm_test_alloc ta;
    void *made;
    fm_error err;
    fm_test_fail_each_allocation(&ta, 64, make_parsed, &c, &made, &err);
    fm_rig_destroy(made);
    /* Memory that stays short, over every part a file can give: the first failure is the one
     * reported, and nothing is left. */
    fm_test_fail_each_allocation_mode(&ta, FM_TEST_FAIL_FROM, 64, make_parsed, &c, &made, &err);
    fm_rig_destroy(made);
    kinds_rig k;
    kinds_open(&k, FM_COMBINE_SEQUENTIAL);
    size_t size;
    char *all = write_text(k.l.rig, k.l.ex, k.l.ph, NULL, &size);
    parse_ctx kc = {all, size};
    for (int mode = FM_TEST_FAIL_ONCE; mode <= FM_TEST_FAIL_FROM; mode++) {
        fm_test_fail_each_allocation_mode(&ta, mode, 256, make_parsed, &kc, &made, &err);
        fm_rig_destroy(made);
    }
    free(all);
    kinds_close(&k);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(default_rig_round_trips_bit_for_bit_additive),
        cmocka_unit_test(default_rig_round_trips_bit_for_bit_sequential),
        cmocka_unit_test(missing_expressions_and_visemes_are_the_defaults),
        cmocka_unit_test(every_muscle_kind_round_trips_additive),
        cmocka_unit_test(every_muscle_kind_round_trips_sequential),
        cmocka_unit_test(writer_gives_each_kind_its_own_fields),
        cmocka_unit_test(save_and_load_through_a_file),
        cmocka_unit_test(mesh_in_an_obj_file_beside),
        cmocka_unit_test(the_base_file_reads),
        cmocka_unit_test(truncated_file_fails_at_its_end),
        cmocka_unit_test(malformed_files_say_what_and_where),
        cmocka_unit_test(names_are_at_most_1023_bytes),
        cmocka_unit_test(too_many_and_too_deep),
        cmocka_unit_test(a_byte_order_mark_is_skipped),
        cmocka_unit_test(mesh_paths_of_a_rig_file),
        cmocka_unit_test(loading_and_saving_refuse_what_they_cannot_do),
        cmocka_unit_test(triangles_and_points_round_trip),
        cmocka_unit_test(a_write_failing_at_any_call_fails_the_write),
        cmocka_unit_test(bad_arguments_are_refused),
        cmocka_unit_test(allocation_failures_leave_nothing),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
