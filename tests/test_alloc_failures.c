/* Allocation failure in both modes for every public function that allocates: each create and
 * load is run with its n-th allocation failing (FM_TEST_FAIL_ONCE) and with every allocation
 * from the n-th on failing (FM_TEST_FAIL_FROM, SQLite's persistent mode), for n = 1, 2, ...
 * until it succeeds. Every failed call must return FM_ERR_OUT_OF_MEMORY with a message, leave
 * its outputs NULL and leak nothing; a call that changes an object (an expression added, a
 * track grown or read into, a face that makes room) must leave it exactly as it was. The
 * writers take no allocator: they are checked to allocate nothing through the objects'. */
#define FM_EXPERIMENTAL /* the geoface loaders */
#include "fm_test.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* ---- what the rows are made from ----------------------------------------------------------- */

/* Inputs shared by the rows, built once with malloc/free (group_setup). */
typedef struct world {
    fm_mesh *face1;               /* the built-in face, detail 1 */
    fm_test_mesh_copy face1_copy; /* its arrays, for fm_mesh_create */
    fm_rig *rig;                  /* the default rig, detail 1, additive */
    const fm_mesh *rig_mesh;
    const fm_muscles *rig_layer;
    fm_muscle_desc *muscles; /* the rig's muscles as built */
    uint32_t muscle_count;
    fm_action_unit_desc *units; /* the rig's action units (pointing into it) */
    uint32_t unit_count;
    fm_expressions *set;  /* the built-in expressions over rig */
    fm_phonemes *visemes; /* the default visemes over rig */
    char *rig_text;       /* fm_rig_write of rig, set and visemes */
    size_t rig_size;
    char *obj_text; /* fm_obj_write of face1 */
    size_t obj_size;
    char *cube_text; /* tests/data/obj_cube_groups.obj */
    size_t cube_size;
    char *track_tsv, *rhubarb_tsv, *rhubarb_json; /* tests/data track files */
    size_t track_tsv_size, rhubarb_tsv_size, rhubarb_json_size;
    unsigned char *glb; /* fm_gltf_write of rig: its action units as morph targets */
    size_t glb_size;
    int facedata;
    fm_mesh *mediapipe;          /* the canonical MediaPipe face (facedata) */
    fm_mesh *mediapipe_prepared; /* opened with its known landmarks (facedata) */
    fm_mesh *geoface;            /* Waters' face (facedata) */
} world;

static world W;

#define OUT(name) FM_TEST_OUT_DIR "/alloc_failures_" name
#define DATA(name) FM_TEST_DATA_DIR "/" name

/* A whole file, malloc'd and NUL-terminated; fails the test when it cannot be read. */
static char *read_whole(const char *path, size_t *size)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        fail_msg("cannot open %s", path);
    char *text = NULL;
    size_t used = 0, cap = 0, got;
    do {
        if (cap - used < 4096) {
            cap = cap * 2 + 4096;
            text = realloc(text, cap + 1);
            assert_non_null(text);
        }
        got = fread(text + used, 1, cap - used, f);
        used += got;
    } while (got > 0);
    fclose(f);
    text[used] = '\0';
    *size = used;
    return text;
}

/* A growing byte buffer: the text a writer gives, or the state of an object (a digest). */
typedef struct bytes {
    unsigned char *data;
    size_t size, cap;
} bytes;

static void bytes_put(bytes *b, const void *data, size_t size)
{
    if (b->cap - b->size < size) {
        b->cap = (b->size + size) * 2 + 64;
        b->data = realloc(b->data, b->cap);
        assert_non_null(b->data);
    }
    if (size)
        memcpy(b->data + b->size, data, size);
    b->size += size;
}

static void bytes_text(bytes *b, const char *s)
{
    bytes_put(b, s ? s : "(null)", strlen(s ? s : "(null)") + 1);
}

static int32_t bytes_sink(void *user, const void *data, size_t size)
{
    bytes_put(user, data, size);
    return 0;
}

/* Two digests of one object, before and after a failed change, must be the same bytes. */
static void assert_same_bytes(const bytes *before, const bytes *after, const char *what)
{
    if (before->size != after->size || memcmp(before->data, after->data, before->size) != 0)
        fail_msg("%s changed: %zu bytes of state before, %zu after%s", what, before->size,
                 after->size, before->size == after->size ? " (different values)" : "");
}

static int group_setup(void **state)
{
    (void)state;
    fm_error err;
    W.face1 = fm_test_builtin_face(1);
    fm_test_mesh_copy_open(&W.face1_copy, W.face1);
    W.rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_rig_info ri = fm_test_rig_info(W.rig);
    W.rig_mesh = ri.mesh;
    W.rig_layer = ri.muscles;
    W.muscle_count = ri.muscle_count;
    W.muscles = calloc(ri.muscle_count, sizeof *W.muscles);
    assert_non_null(W.muscles);
    for (uint32_t m = 0; m < ri.muscle_count; m++) {
        fm_muscle_desc_default(&W.muscles[m], FM_MUSCLE_LINEAR);
        assert_int_equal(fm_muscles_get_muscle(W.rig_layer, m, &W.muscles[m], NULL), FM_OK);
    }
    W.unit_count = ri.action_unit_count;
    W.units = calloc(ri.action_unit_count, sizeof *W.units);
    assert_non_null(W.units);
    for (uint32_t u = 0; u < ri.action_unit_count; u++) {
        fm_action_unit_desc_default(&W.units[u]);
        assert_int_equal(fm_rig_get_action_unit(W.rig, u, &W.units[u]), FM_OK);
    }
    assert_int_equal(fm_expressions_create(W.rig, NULL, &W.set, &err), FM_OK);
    assert_int_equal(fm_phonemes_create(W.rig, NULL, &W.visemes, &err), FM_OK);

    bytes b = {0};
    assert_int_equal(fm_rig_write(W.rig, W.set, W.visemes, NULL, bytes_sink, &b, &err), FM_OK);
    W.rig_text = (char *)b.data;
    W.rig_size = b.size;
    memset(&b, 0, sizeof b);
    assert_int_equal(fm_obj_write(W.face1, NULL, 12, bytes_sink, &b, &err), FM_OK);
    W.obj_text = (char *)b.data;
    W.obj_size = b.size;

    /* Files for the loaders: the rig with its mesh inline, the rig with its mesh in an OBJ
     * file beside it, and the built-in face's own landmarks as a landmarks file. */
    if (fm_rig_save(W.rig, W.set, W.visemes, NULL, OUT("rig.json"), &err) != FM_OK)
        fail_msg("%s", err.message);
    if (fm_obj_save(W.rig_mesh, NULL, 12, OUT("rig_mesh.obj"), &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_rig_file_desc rd;
    fm_rig_file_desc_default(&rd);
    rd.mesh_path = "alloc_failures_rig_mesh.obj";
    if (fm_rig_save(W.rig, W.set, W.visemes, &rd, OUT("rig_obj.json"), &err) != FM_OK)
        fail_msg("%s", err.message);
    FILE *f = fopen(OUT("landmarks.json"), "wb");
    assert_non_null(f);
    fprintf(f, "{\"landmarks\": {");
    for (uint32_t l = 0; l < W.face1_copy.desc.landmark_count; l++)
        fprintf(f, "%s\"%s\": %u", l ? ", " : "", W.face1_copy.landmarks[l].name,
                (unsigned)W.face1_copy.landmarks[l].vertex);
    fprintf(f, "}}\n");
    assert_int_equal(fclose(f), 0);

    memset(&b, 0, sizeof b);
    assert_int_equal(fm_gltf_write(W.rig, NULL, bytes_sink, &b, &err), FM_OK);
    W.glb = b.data;
    W.glb_size = b.size;
    if (fm_gltf_save(W.rig, NULL, OUT("rig.glb"), &err) != FM_OK)
        fail_msg("%s", err.message);

    W.cube_text = read_whole(DATA("obj_cube_groups.obj"), &W.cube_size);
    W.track_tsv = read_whole(DATA("track_bob.tsv"), &W.track_tsv_size);
    W.rhubarb_tsv = read_whole(DATA("rhubarb_bob.tsv"), &W.rhubarb_tsv_size);
    W.rhubarb_json = read_whole(DATA("rhubarb_bob.json"), &W.rhubarb_json_size);

    W.facedata = fm_test_have_facedata();
    if (W.facedata) {
        fm_mesh_prepare_info info;
        W.mediapipe = fm_test_mediapipe(0);
        W.mediapipe_prepared = fm_test_prepare_mediapipe(W.mediapipe, 0, &info);
        if (fm_waters_load_face(fm_test_facedata(0, "waters/faceline.dat"),
                                fm_test_facedata(1, "waters/index.dat"), NULL, &W.geoface,
                                &err) != FM_OK)
            fail_msg("%s", err.message);
    }
    return 0;
}

static int group_teardown(void **state)
{
    (void)state;
    fm_mesh_destroy(W.geoface);
    fm_mesh_destroy(W.mediapipe_prepared);
    fm_mesh_destroy(W.mediapipe);
    free(W.glb);
    free(W.rhubarb_json);
    free(W.rhubarb_tsv);
    free(W.track_tsv);
    free(W.cube_text);
    free(W.obj_text);
    free(W.rig_text);
    fm_phonemes_destroy(W.visemes);
    fm_expressions_destroy(W.set);
    free(W.units);
    free(W.muscles);
    fm_rig_destroy(W.rig);
    fm_test_mesh_copy_close(&W.face1_copy);
    fm_mesh_destroy(W.face1);
    return 0;
}

/* ---- the rows ------------------------------------------------------------------------------ */

/* One row of the table: a public function on one input, in one of three forms.
 *  - A create or load (make): fm_test_fail_each_allocation_mode runs it; destroy frees what
 *    it made.
 *  - A change of an object (open, change, digest, close): open makes the object with the
 *    failing allocator (nothing fails yet); change is tried with the n-th allocation failing;
 *    digest gives the object's observable state, which a failed change must keep.
 *  - A writer (open, change, close with never_allocates): the objects it writes are built
 *    with the counting allocator, which then fails every call; the writer must still succeed
 *    and make no call. */
typedef struct row row;
struct row {
    const char *function;
    const char *input;
    int needs_facedata;
    long most; /* attempts allowed before the test gives up */
    fm_test_make_fn make;
    void (*destroy)(void *made);
    void *(*open)(const fm_allocator *allocator);
    fm_result (*change)(void *object, fm_error *err);
    void (*digest)(const void *object, bytes *out);
    void (*close)(void *object);
    int never_allocates;
    int keeps_room; /* a failed change may keep the room it grew (see the track reads) */
    long room_kept; /* failures that did */
    long points[2]; /* failure points found, per mode (FM_TEST_FAIL_ONCE, FM_TEST_FAIL_FROM) */
    int ran;
};

#define ARG_OF(ctx) (((const row *)(ctx))->input)

/* ---- creates and loads ---- */

static fm_result make_mesh(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    (void)ctx;
    fm_mesh_desc d = W.face1_copy.desc;
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_mesh_create(&d, &mesh, err);
    *made = mesh;
    return r;
}

static void destroy_mesh(void *made) { fm_mesh_destroy(made); }

static fm_result make_builtin(uint32_t detail, const fm_allocator *allocator, void **made,
                              fm_error *err)
{
    fm_builtin_face_desc d;
    fm_builtin_face_desc_default(&d);
    d.detail = detail;
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_builtin_face_create(&d, &mesh, err);
    *made = mesh;
    return r;
}

static fm_result make_builtin_1(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_builtin(1, a, made, err);
}

static fm_result make_builtin_3(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_builtin(3, a, made, err);
}

static fm_result make_obj_text(const char *text, size_t size, const fm_allocator *allocator,
                               void **made, fm_error *err)
{
    fm_obj_read_desc d;
    fm_obj_read_desc_default(&d);
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_obj_parse(text, size, "face.obj", &d, &mesh, err);
    *made = mesh;
    return r;
}

static fm_result make_obj_cube(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_obj_text(W.cube_text, W.cube_size, a, made, err);
}

static fm_result make_obj_face(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_obj_text(W.obj_text, W.obj_size, a, made, err);
}

static fm_result make_obj_load(const char *path, const fm_allocator *allocator, void **made,
                               fm_error *err)
{
    fm_obj_read_desc d;
    fm_obj_read_desc_default(&d);
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_obj_load(path, &d, &mesh, err);
    *made = mesh;
    return r;
}

static fm_result make_obj_load_cube(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_obj_load(DATA("obj_cube_groups.obj"), a, made, err);
}

static fm_result make_obj_load_mediapipe(void *ctx, const fm_allocator *a, void **made,
                                         fm_error *err)
{
    (void)ctx;
    return make_obj_load(fm_test_facedata(0, "mediapipe/canonical_face_model.obj"), a, made, err);
}

static fm_result make_prepare_builtin(void *ctx, const fm_allocator *allocator, void **made,
                                      fm_error *err)
{
    (void)ctx;
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.landmarks_path = OUT("landmarks.json");
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_mesh_prepare_info info = {.struct_size = sizeof info};
    fm_result r = fm_mesh_prepare(W.face1, &d, &mesh, &info, err);
    *made = mesh;
    return r;
}

static fm_result make_prepare_mediapipe(void *ctx, const fm_allocator *allocator, void **made,
                                        fm_error *err)
{
    (void)ctx;
    const fm_landmark_desc *table;
    uint32_t count;
    assert_int_equal(fm_known_landmarks("mediapipe", 468, &table, &count), FM_OK);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    d.landmarks = table;
    d.landmark_count = count;
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_mesh_prepare(W.mediapipe, &d, &mesh, NULL, err);
    *made = mesh;
    return r;
}

static fm_result make_layer(int32_t mode, const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.mode = mode;
    d.muscles = W.muscles;
    d.muscle_count = W.muscle_count;
    d.allocator = allocator;
    fm_muscles *layer = *made;
    fm_result r = fm_muscles_create(W.rig_mesh, &d, &layer, err);
    *made = layer;
    return r;
}

static fm_result make_layer_additive(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_layer(FM_COMBINE_ADDITIVE, a, made, err);
}

static fm_result make_layer_sequential(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_layer(FM_COMBINE_SEQUENTIAL, a, made, err);
}

static void destroy_layer(void *made) { fm_muscles_destroy(made); }

static fm_result make_rig(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    (void)ctx;
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = W.rig_layer;
    d.action_units = W.units;
    d.action_unit_count = W.unit_count;
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_result r = fm_rig_create(&d, &rig, err);
    *made = rig;
    return r;
}

static void destroy_rig(void *made) { fm_rig_destroy(made); }

static fm_result make_default_rig(uint32_t detail, int32_t mode, const fm_allocator *allocator,
                                  void **made, fm_error *err)
{
    fm_default_rig_desc d;
    fm_default_rig_desc_default(&d);
    d.detail = detail;
    d.mode = mode;
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_result r = fm_rig_create_default(&d, &rig, err);
    *made = rig;
    return r;
}

static fm_result make_default_rig_1(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_default_rig(1, FM_COMBINE_ADDITIVE, a, made, err);
}

static fm_result make_default_rig_3_sequential(void *ctx, const fm_allocator *a, void **made,
                                               fm_error *err)
{
    (void)ctx;
    return make_default_rig(3, FM_COMBINE_SEQUENTIAL, a, made, err);
}

static fm_result make_landmark_rig(const fm_mesh *mesh, const char *landmarks_path,
                                   const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_landmark_rig_desc d;
    fm_landmark_rig_desc_default(&d);
    d.landmarks_path = landmarks_path;
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_result r = fm_rig_create_from_landmarks(mesh, &d, &rig, err);
    *made = rig;
    return r;
}

static fm_result make_landmark_rig_builtin(void *ctx, const fm_allocator *a, void **made,
                                           fm_error *err)
{
    (void)ctx;
    return make_landmark_rig(W.face1, OUT("landmarks.json"), a, made, err);
}

static fm_result make_landmark_rig_mediapipe(void *ctx, const fm_allocator *a, void **made,
                                             fm_error *err)
{
    (void)ctx;
    return make_landmark_rig(W.mediapipe_prepared, NULL, a, made, err);
}

static fm_result make_set(int builtin, const fm_allocator *allocator, void **made, fm_error *err)
{
    static const char *const grin_units[] = {"AU6", "AU12"};
    static const float grin_values[] = {0.4f, 0.9f};
    static const char *const brow_units[] = {"AU1", "AU2", "AU4"};
    static const float brow_values[] = {0.5f, 0.5f, 0.25f};
    const fm_expression_desc mine[] = {fm_test_expression("grin", grin_units, grin_values, 2),
                                       fm_test_expression("brows", brow_units, brow_values, 3)};
    fm_expressions_desc d;
    fm_expressions_desc_default(&d);
    d.builtin = (uint32_t)builtin;
    if (!builtin) {
        d.expressions = mine;
        d.expression_count = 2;
    }
    d.allocator = allocator;
    fm_expressions *set = *made;
    fm_result r = fm_expressions_create(W.rig, &d, &set, err);
    *made = set;
    return r;
}

static fm_result make_builtin_set(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_set(1, a, made, err);
}

static fm_result make_own_set(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_set(0, a, made, err);
}

static void destroy_set(void *made) { fm_expressions_destroy(made); }

static fm_result make_visemes(int replaced, const fm_allocator *allocator, void **made,
                              fm_error *err)
{
    static const char *const pp_units[] = {"AU24", "AU22"};
    static const float pp_values[] = {0.8f, 0.2f};
    fm_viseme_desc v[2];
    fm_viseme_desc_default(&v[0]);
    v[0].name = "PP";
    v[0].count = 2;
    v[0].action_units = pp_units;
    v[0].values = pp_values;
    fm_viseme_desc_default(&v[1]);
    v[1].name = "sil"; /* the rest pose */
    fm_phonemes_desc d;
    fm_phonemes_desc_default(&d);
    if (replaced) {
        d.visemes = v;
        d.viseme_count = 2;
    }
    d.allocator = allocator;
    fm_phonemes *ph = *made;
    fm_result r = fm_phonemes_create(W.rig, &d, &ph, err);
    *made = ph;
    return r;
}

static fm_result make_default_visemes(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_visemes(0, a, made, err);
}

static fm_result make_replaced_visemes(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_visemes(1, a, made, err);
}

static void destroy_visemes(void *made) { fm_phonemes_destroy(made); }

static fm_result make_track(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    (void)ctx;
    fm_track_desc d;
    fm_track_desc_default(&d);
    d.expressions = W.set;
    d.allocator = allocator;
    fm_track *track = *made;
    fm_result r = fm_track_create(W.visemes, &d, &track, err);
    *made = track;
    return r;
}

static void destroy_track(void *made) { fm_track_destroy(made); }

static fm_result make_face(const fm_rig *rig, const fm_expressions *set,
                           const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_face_desc d;
    fm_face_desc_default(&d);
    d.rig = rig;
    d.expressions = set;
    d.detail = rig ? 0 : 1;
    d.allocator = allocator;
    fm_face *face = *made;
    fm_result r = fm_face_create(&d, &face, err);
    *made = face;
    return r;
}

static fm_result make_ready_face(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_face(NULL, NULL, a, made, err);
}

static fm_result make_face_over_rig(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_face(W.rig, W.set, a, made, err);
}

static void destroy_face(void *made) { fm_face_destroy(made); }

/* A rig file read with all three outputs asked for (or the rig only): on failure each must be
 * NULL; on success the expressions and visemes are checked and freed here, so that what is
 * made is the rig, destroyed last. */
static fm_result read_rig(const char *path, int all, const fm_allocator *allocator, void **made,
                          fm_error *err)
{
    fm_rig_file_desc d;
    fm_rig_file_desc_default(&d);
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_expressions *set = (fm_expressions *)(uintptr_t)1;
    fm_phonemes *ph = (fm_phonemes *)(uintptr_t)1;
    fm_result r = path ? fm_rig_load(path, &d, &rig, all ? &set : NULL, all ? &ph : NULL, err)
                       : fm_rig_parse(W.rig_text, W.rig_size, "rig.json", &d, &rig,
                                      all ? &set : NULL, all ? &ph : NULL, err);
    if (all && r != FM_OK) {
        if (set || ph)
            fail_msg("a failed rig read left expressions %p, visemes %p", (void *)set, (void *)ph);
    } else if (all) {
        assert_int_equal(fm_test_expressions_info(set).expression_count,
                         fm_test_expressions_info(W.set).expression_count);
        fm_expressions_destroy(set);
        fm_phonemes_destroy(ph);
    }
    *made = rig;
    return r;
}

static fm_result make_rig_parse_all(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return read_rig(NULL, 1, a, made, err);
}

static fm_result make_rig_parse_rig(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return read_rig(NULL, 0, a, made, err);
}

static fm_result make_rig_load_inline(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return read_rig(OUT("rig.json"), 1, a, made, err);
}

static fm_result make_rig_load_obj(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return read_rig(OUT("rig_obj.json"), 1, a, made, err);
}

static fm_result make_waters(const char *faceline, const char *index, const fm_allocator *allocator,
                             void **made, fm_error *err)
{
    fm_waters_desc d;
    fm_waters_desc_default(&d);
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_waters_load_face(faceline, index, &d, &mesh, err);
    *made = mesh;
    return r;
}

static fm_result make_waters_small(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_waters(DATA("waters_small_faceline.dat"), DATA("waters_small_index.dat"), a, made,
                       err);
}

static fm_result make_waters_geoface(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_waters(fm_test_facedata(0, "waters/faceline.dat"),
                       fm_test_facedata(1, "waters/index.dat"), a, made, err);
}

static fm_result make_waters_muscles(void *ctx, const fm_allocator *allocator, void **made,
                                     fm_error *err)
{
    (void)ctx;
    fm_waters_desc d;
    fm_waters_desc_default(&d);
    d.allocator = allocator;
    fm_muscles *layer = *made;
    fm_result r = fm_waters_load_muscles(W.geoface, fm_test_facedata(2, "waters/muscle.dat"), &d,
                                         &layer, err);
    *made = layer;
    return r;
}

static fm_result make_waters_expressions(void *ctx, const fm_allocator *allocator, void **made,
                                         fm_error *err)
{
    (void)ctx;
    fm_waters_desc d;
    fm_waters_desc_default(&d);
    d.allocator = allocator;
    fm_activation_table *table = *made;
    fm_result r = fm_waters_load_expressions(fm_test_facedata(3, "waters/expression-macros.dat"),
                                             18, &d, &table, err);
    *made = table;
    return r;
}

static void destroy_table(void *made) { fm_activation_table_destroy(made); }

/* A solver over the rig: its action units at every vertex, or ARKit's 52 with the pose. */
static fm_result make_solver(int32_t space, uint32_t flags, const fm_allocator *allocator,
                             void **made, fm_error *err)
{
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.space = space;
    d.flags = flags;
    d.allocator = allocator;
    fm_solver *solver = *made;
    fm_result r = fm_solver_create(W.rig, &d, &solver, err);
    *made = solver;
    return r;
}
static fm_result make_solver_units(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_solver(FM_SOLVE_ACTION_UNITS, 0, a, made, err);
}
static fm_result make_solver_arkit(void *ctx, const fm_allocator *a, void **made, fm_error *err)
{
    (void)ctx;
    return make_solver(FM_SOLVE_ARKIT, FM_SOLVE_ALIGN, a, made, err);
}
static void destroy_solver(void *made) { fm_solver_destroy(made); }

/* A glTF file's mesh and, when asked for, its morph targets as shape muscles: both are made by
 * one call, so the pair is what the row makes (the pair itself is the test's, not counted). */
typedef struct gltf_pair {
    fm_mesh *mesh;
    fm_muscles *shapes;
} gltf_pair;
static fm_result make_gltf(int from_file, int shapes, const fm_allocator *allocator, void **made,
                           fm_error *err)
{
    gltf_pair *pair = calloc(1, sizeof *pair);
    assert_non_null(pair);
    fm_gltf_read_desc d;
    fm_gltf_read_desc_default(&d);
    d.allocator = allocator;
    fm_muscles **out_shapes = shapes ? &pair->shapes : NULL;
    fm_result r = from_file
                      ? fm_gltf_load(OUT("rig.glb"), &d, &pair->mesh, out_shapes, err)
                      : fm_gltf_parse(W.glb, W.glb_size, "rig.glb", &d, &pair->mesh, out_shapes,
                                      err);
    if (r != FM_OK) {
        if (pair->mesh || pair->shapes)
            fail_msg("fm_gltf_%s failed (%d) but gave objects", from_file ? "load" : "parse",
                     (int)r);
        free(pair);
        pair = NULL;
    }
    *made = pair;
    return r;
}
static fm_result make_gltf_parse_mesh(void *ctx, const fm_allocator *a, void **made,
                                      fm_error *err)
{
    (void)ctx;
    return make_gltf(0, 0, a, made, err);
}
static fm_result make_gltf_parse_shapes(void *ctx, const fm_allocator *a, void **made,
                                        fm_error *err)
{
    (void)ctx;
    return make_gltf(0, 1, a, made, err);
}
static fm_result make_gltf_load_shapes(void *ctx, const fm_allocator *a, void **made,
                                       fm_error *err)
{
    (void)ctx;
    return make_gltf(1, 1, a, made, err);
}
static void destroy_gltf(void *made)
{
    gltf_pair *pair = made;
    if (!pair)
        return;
    fm_muscles_destroy(pair->shapes); /* the layer references the mesh: it goes first */
    fm_mesh_destroy(pair->mesh);
    free(pair);
}

/* ---- changes of an object ---- */

/* A set over the rig with the built-in expressions, through `allocator`. */
static void *open_set(const fm_allocator *allocator)
{
    void *set = NULL;
    fm_error err;
    if (make_set(1, allocator, &set, &err) != FM_OK)
        fail_msg("%s", err.message);
    return set;
}

static fm_result add_expression(void *object, fm_error *err)
{
    static const char *const units[] = {"AU12L", "AU6", "AU25"};
    static const float values[] = {1.0f, 0.3f, 0.6f};
    fm_expression_desc d = fm_test_expression("half_grin", units, values, 3);
    return fm_expressions_add(object, &d, err);
}

static void digest_set(const void *object, bytes *out)
{
    const fm_expressions *set = object;
    fm_expressions_info info = fm_test_expressions_info(set);
    bytes_put(out, &info.expression_count, sizeof info.expression_count);
    for (uint32_t e = 0; e < info.expression_count; e++) {
        fm_expression_desc d;
        fm_expression_desc_default(&d);
        assert_int_equal(fm_expressions_get(set, e, &d), FM_OK);
        bytes_text(out, d.name);
        bytes_put(out, &d.count, sizeof d.count);
        for (uint32_t k = 0; k < d.count; k++) {
            bytes_text(out, d.action_units[k]);
            bytes_put(out, &d.values[k], sizeof d.values[k]);
        }
        uint32_t found = UINT32_MAX;
        assert_int_equal(fm_expressions_find(set, d.name, &found), FM_OK);
        bytes_put(out, &found, sizeof found);
    }
    /* The name the failed add tried must stay unknown. */
    uint32_t index;
    int32_t known = fm_expressions_find(set, "half_grin", &index) == FM_OK;
    bytes_put(out, &known, sizeof known);
}

static void close_set(void *object) { fm_expressions_destroy(object); }

/* A track over the default visemes and the built-in set, room for one phoneme and one key,
 * holding a phoneme (before time 0, so that the test files can follow it) and a key. */
static void *open_track(const fm_allocator *allocator)
{
    fm_track_desc d;
    fm_track_desc_default(&d);
    d.expressions = W.set;
    d.phoneme_capacity = 1;
    d.key_capacity = 1;
    d.allocator = allocator;
    fm_track *track = NULL;
    fm_error err;
    if (fm_track_create(W.visemes, &d, &track, &err) != FM_OK ||
        fm_track_add_phoneme(track, -0.2, -0.02, 22 /* M */, 1.0f, &err) != FM_OK ||
        fm_track_add_expression_key(track, -0.1, "smile", 0.5f, &err) != FM_OK)
        fail_msg("%s", err.message);
    return track;
}

static fm_result add_phoneme(void *object, fm_error *err)
{
    return fm_track_add_phoneme(object, 0.0, 0.15, 1 /* AA */, 1.0f, err);
}

static fm_result add_key(void *object, fm_error *err)
{
    return fm_track_add_expression_key(object, 0.3, "frown", 0.7f, err);
}

static fm_result parse_track_tsv(void *object, fm_error *err)
{
    return fm_track_parse(object, W.track_tsv, W.track_tsv_size, "bob.tsv", FM_TRACK_FORMAT_TSV,
                          err);
}

static fm_result parse_rhubarb_tsv(void *object, fm_error *err)
{
    return fm_track_parse(object, W.rhubarb_tsv, W.rhubarb_tsv_size, "bob.tsv",
                          FM_TRACK_FORMAT_RHUBARB_TSV, err);
}

static fm_result parse_rhubarb_json(void *object, fm_error *err)
{
    return fm_track_parse(object, W.rhubarb_json, W.rhubarb_json_size, "bob.json",
                          FM_TRACK_FORMAT_RHUBARB_JSON, err);
}

/* A Live Link Face recording of two frames, two shapes and a head rotation column. */
static fm_result parse_live_link(void *object, fm_error *err)
{
    static const char csv[] = "Timecode,BlendShapeCount,EyeBlinkLeft,JawOpen,HeadYaw\n"
                              "00:00:01:00.000,3,0.25,0.5,0.1\n"
                              "00:00:01:12.500,3,0.75,0.125,0.2\n";
    return fm_track_parse(object, csv, sizeof csv - 1, "take.csv", FM_TRACK_FORMAT_LIVE_LINK_CSV,
                          err);
}

static fm_result load_track_tsv(void *object, fm_error *err)
{
    return fm_track_load(object, DATA("track_bob.tsv"), FM_TRACK_FORMAT_TSV, err);
}

static fm_result load_rhubarb_json(void *object, fm_error *err)
{
    return fm_track_load(object, DATA("rhubarb_bob.json"), FM_TRACK_FORMAT_RHUBARB_JSON, err);
}

/* What a track holds and gives: its counts, phonemes, and its output at times around them. */
static void digest_track(const void *object, bytes *out)
{
    const fm_track *track = object;
    fm_track_info info = fm_test_track_info(track);
    bytes_put(out, &info.phoneme_count, sizeof info.phoneme_count);
    bytes_put(out, &info.key_count, sizeof info.key_count);
    bytes_put(out, &info.end_time, sizeof info.end_time);
    for (uint32_t p = 0; p < info.phoneme_count; p++) {
        fm_timed_phoneme tp;
        assert_int_equal(fm_track_get_phoneme(track, p, &tp), FM_OK);
        bytes_put(out, &tp.start, sizeof tp.start);
        bytes_put(out, &tp.end, sizeof tp.end);
        bytes_put(out, &tp.phoneme, sizeof tp.phoneme);
        bytes_put(out, &tp.weight, sizeof tp.weight);
    }
    float values[256], weights[64], presence;
    assert_true(W.unit_count <= COUNT_OF(values));
    uint32_t expressions = fm_test_expressions_info(W.set).expression_count;
    assert_true(expressions <= COUNT_OF(weights));
    for (int k = -30; k <= 120; k++) {
        double t = k * 0.01;
        assert_int_equal(fm_track_evaluate(track, t, values, W.unit_count, &presence), FM_OK);
        for (uint32_t e = 0; e < expressions; e++)
            weights[e] = -1.0f;
        assert_int_equal(fm_track_evaluate_expressions(track, t, weights, expressions), FM_OK);
        bytes_put(out, values, sizeof(float) * W.unit_count);
        bytes_put(out, &presence, sizeof presence);
        bytes_put(out, weights, sizeof(float) * expressions);
    }
}

static void close_track(void *object) { fm_track_destroy(object); }

/* A face over the rig and a set of its own, which gains an expression after the face was
 * made: setting it makes the face find room for its weight. */
typedef struct grown_face {
    fm_expressions *set; /* malloc'd, as the track: only the face's allocations are counted */
    fm_track *track;     /* speech over the set, with a key of the new expression */
    fm_face *face;
} grown_face;

static void *open_grown_face(const fm_allocator *allocator)
{
    grown_face *g = calloc(1, sizeof *g);
    assert_non_null(g);
    fm_error err;
    g->set = open_set(NULL);
    void *face = NULL;
    if (make_face(W.rig, g->set, allocator, &face, &err) != FM_OK)
        fail_msg("%s", err.message);
    g->face = face;
    if (fm_face_set_expression(g->face, "smile", 0.6f, &err) != FM_OK ||
        fm_face_set_action_unit(g->face, "AU4", 0.3f, &err) != FM_OK ||
        add_expression(g->set, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = g->set;
    if (fm_track_create(W.visemes, &td, &g->track, &err) != FM_OK ||
        fm_track_add_phoneme(g->track, 0.0, 0.2, 1 /* AA */, 1.0f, &err) != FM_OK ||
        fm_track_add_expression_key(g->track, 0.0, "half_grin", 0.9f, &err) != FM_OK)
        fail_msg("%s", err.message);
    return g;
}

static fm_result set_new_expression(void *object, fm_error *err)
{
    grown_face *g = object;
    return fm_face_set_expression(g->face, "half_grin", 0.8f, err);
}

static fm_result set_new_expressions(void *object, fm_error *err)
{
    grown_face *g = object;
    float weights[64] = {0};
    uint32_t count = fm_test_expressions_info(g->set).expression_count;
    assert_true(count <= COUNT_OF(weights));
    weights[count - 1] = 0.5f;
    return fm_face_set_expressions(g->face, weights, count, err);
}

static fm_result set_speaking_track(void *object, fm_error *err)
{
    grown_face *g = object;
    return fm_face_set_track(g->face, g->track, 0.1, err);
}

static void digest_face(const void *object, bytes *out)
{
    const grown_face *g = object;
    fm_face_info info = fm_test_face_info(g->face);
    bytes_put(out, &info.expression_count, sizeof info.expression_count);
    float act[512];
    assert_true(info.muscle_count <= COUNT_OF(act));
    assert_int_equal(fm_face_get_activations(g->face, act, info.muscle_count), FM_OK);
    bytes_put(out, act, sizeof(float) * info.muscle_count);
    float *pos = fm_test_evaluate(g->face);
    bytes_put(out, pos, sizeof(float) * 3 * info.vertex_count);
    free(pos);
}

static void close_grown_face(void *object)
{
    grown_face *g = object;
    fm_face_destroy(g->face);
    fm_track_destroy(g->track);
    fm_expressions_destroy(g->set);
    free(g);
}

/* ---- writers ---- */

/* A rig, its expressions and visemes, all through one allocator, to be written. */
typedef struct written {
    fm_rig *rig;
    fm_expressions *set;
    fm_phonemes *visemes;
    bytes text;
} written;

static void *open_written(const fm_allocator *allocator)
{
    written *w = calloc(1, sizeof *w);
    assert_non_null(w);
    void *made = NULL;
    fm_error err;
    if (make_default_rig(1, FM_COMBINE_ADDITIVE, allocator, &made, &err) != FM_OK)
        fail_msg("%s", err.message);
    w->rig = made;
    fm_expressions_desc ed;
    fm_expressions_desc_default(&ed);
    ed.allocator = allocator;
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    pd.allocator = allocator;
    if (fm_expressions_create(w->rig, &ed, &w->set, &err) != FM_OK ||
        fm_phonemes_create(w->rig, &pd, &w->visemes, &err) != FM_OK)
        fail_msg("%s", err.message);
    return w;
}

static fm_result write_rig(void *object, fm_error *err)
{
    written *w = object;
    fm_result r = fm_rig_write(w->rig, w->set, w->visemes, NULL, bytes_sink, &w->text, err);
    /* The same objects as the world's: the same text. */
    if (r == FM_OK &&
        (w->text.size != W.rig_size || memcmp(w->text.data, W.rig_text, W.rig_size) != 0))
        fail_msg("fm_rig_write gave %zu bytes, %zu expected or different", w->text.size,
                 W.rig_size);
    return r;
}

static fm_result save_rig(void *object, fm_error *err)
{
    written *w = object;
    return fm_rig_save(w->rig, w->set, w->visemes, NULL, OUT("rig_saved.json"), err);
}

static fm_result save_obj(void *object, fm_error *err)
{
    written *w = object;
    return fm_obj_save(fm_test_rig_info(w->rig).mesh, NULL, 12, OUT("mesh_saved.obj"), err);
}

static fm_result write_obj(void *object, fm_error *err)
{
    written *w = object;
    return fm_obj_write(fm_test_rig_info(w->rig).mesh, NULL, 12, bytes_sink, &w->text, err);
}

static void close_written(void *object)
{
    written *w = object;
    fm_phonemes_destroy(w->visemes);
    fm_expressions_destroy(w->set);
    fm_rig_destroy(w->rig);
    free(w->text.data);
    free(w);
}

/* ---- the table ----------------------------------------------------------------------------- */

#define MAKE(fn, in, n, mk, ds)                                                                    \
    {                                                                                              \
        .function = fn, .input = in, .most = n, .make = mk, .destroy = ds                          \
    }
/* A row that needs the reference data. */
#define MAKE_FD(fn, in, n, mk, ds)                                                                 \
    {                                                                                              \
        .function = fn, .input = in, .needs_facedata = 1, .most = n, .make = mk, .destroy = ds     \
    }
#define CHANGE(fn, in, n, op, ch, dg, cl)                                                          \
    {                                                                                              \
        .function = fn, .input = in, .most = n, .open = op, .change = ch, .digest = dg,            \
        .close = cl                                                                                \
    }
/* A change whose failure may keep a grown array (same blocks, more bytes; freed with the
 * object), the observable state unchanged. */
#define CHANGE_KEEPS_ROOM(fn, in, n, op, ch, dg, cl)                                               \
    {                                                                                              \
        .function = fn, .input = in, .most = n, .open = op, .change = ch, .digest = dg,            \
        .close = cl, .keeps_room = 1                                                               \
    }
#define WRITER(fn, in, ch)                                                                         \
    {                                                                                              \
        .function = fn, .input = in, .most = 1, .open = open_written, .change = ch,                \
        .close = close_written, .never_allocates = 1                                               \
    }

/* Every public function whose comment says it allocates (an "Allocates:" line, or a loader or
 * create), on the inputs that reach its allocating paths. */
static row ROWS[] = {
    MAKE("fm_mesh_create", "the built-in face's arrays (groups, landmarks, UVs)", 100, make_mesh,
         destroy_mesh),
    MAKE("fm_builtin_face_create", "detail 1", 100, make_builtin_1, destroy_mesh),
    MAKE("fm_builtin_face_create", "detail 3", 100, make_builtin_3, destroy_mesh),
    MAKE("fm_obj_parse", "a cube in three groups, with UVs", 100, make_obj_cube, destroy_mesh),
    MAKE("fm_obj_parse", "the built-in face as written", 100, make_obj_face, destroy_mesh),
    MAKE("fm_obj_load", "tests/data/obj_cube_groups.obj", 100, make_obj_load_cube, destroy_mesh),
    MAKE_FD("fm_obj_load", "the MediaPipe canonical face", 100, make_obj_load_mediapipe,
            destroy_mesh),
    MAKE("fm_mesh_prepare", "the built-in face and a landmarks file", 200, make_prepare_builtin,
         destroy_mesh),
    MAKE_FD("fm_mesh_prepare", "MediaPipe with its known landmarks (cut)", 200,
            make_prepare_mediapipe, destroy_mesh),
    MAKE("fm_muscles_create", "the default rig's muscles, additive", 200, make_layer_additive,
         destroy_layer),
    MAKE("fm_muscles_create", "the default rig's muscles, sequential", 200, make_layer_sequential,
         destroy_layer),
    MAKE("fm_rig_create", "the default rig's layer and action units", 200, make_rig, destroy_rig),
    MAKE("fm_rig_create_default", "detail 1, additive", 1000, make_default_rig_1, destroy_rig),
    MAKE("fm_rig_create_default", "detail 3, sequential", 1000, make_default_rig_3_sequential,
         destroy_rig),
    MAKE("fm_rig_create_from_landmarks", "the built-in face and a landmarks file", 1000,
         make_landmark_rig_builtin, destroy_rig),
    MAKE_FD("fm_rig_create_from_landmarks", "MediaPipe, prepared", 1000,
            make_landmark_rig_mediapipe, destroy_rig),
    MAKE("fm_expressions_create", "the built-in set", 200, make_builtin_set, destroy_set),
    MAKE("fm_expressions_create", "two of its own, no built-in ones", 200, make_own_set,
         destroy_set),
    MAKE("fm_phonemes_create", "the default visemes", 200, make_default_visemes, destroy_visemes),
    MAKE("fm_phonemes_create", "two visemes replaced", 200, make_replaced_visemes, destroy_visemes),
    MAKE("fm_track_create", "default capacities, with expressions", 100, make_track, destroy_track),
    MAKE("fm_face_create", "a ready face (no rig), detail 1", 1000, make_ready_face, destroy_face),
    MAKE("fm_face_create", "over a rig and expressions", 100, make_face_over_rig, destroy_face),
    MAKE("fm_rig_parse", "the default rig with expressions and visemes", 2000, make_rig_parse_all,
         destroy_rig),
    MAKE("fm_rig_parse", "the rig only", 2000, make_rig_parse_rig, destroy_rig),
    MAKE("fm_rig_load", "a file, mesh inline", 2000, make_rig_load_inline, destroy_rig),
    MAKE("fm_rig_load", "a file, mesh in an OBJ file beside it", 2000, make_rig_load_obj,
         destroy_rig),
    MAKE("fm_waters_load_face", "tests/data/waters_small_*.dat", 100, make_waters_small,
         destroy_mesh),
    MAKE_FD("fm_waters_load_face", "geoface's faceline.dat and index.dat", 100, make_waters_geoface,
            destroy_mesh),
    MAKE_FD("fm_waters_load_muscles", "geoface's muscle.dat", 100, make_waters_muscles,
            destroy_layer),
    MAKE_FD("fm_waters_load_expressions", "geoface's expression-macros.dat", 100,
            make_waters_expressions, destroy_table),
    MAKE("fm_solver_create", "the rig's action units, every vertex", 100, make_solver_units,
         destroy_solver),
    MAKE("fm_solver_create", "ARKit's 52 with the pose", 100, make_solver_arkit, destroy_solver),
    MAKE("fm_gltf_parse", "the rig's GLB, the mesh only", 200, make_gltf_parse_mesh,
         destroy_gltf),
    MAKE("fm_gltf_parse", "the rig's GLB, mesh and morph targets", 500, make_gltf_parse_shapes,
         destroy_gltf),
    MAKE("fm_gltf_load", "the rig's GLB file, mesh and morph targets", 500,
         make_gltf_load_shapes, destroy_gltf),
    CHANGE("fm_expressions_add", "a new expression to the built-in set", 100, open_set,
           add_expression, digest_set, close_set),
    CHANGE("fm_track_add_phoneme", "past the capacity", 100, open_track, add_phoneme, digest_track,
           close_track),
    CHANGE("fm_track_add_expression_key", "past the key capacity", 100, open_track, add_key,
           digest_track, close_track),
    /* A track read grows the track phoneme by phoneme; when a later allocation fails it puts
     * the count back but keeps the bigger array (lib/speech/io_track.c parse(): same blocks,
     * 24 bytes more per phoneme of room). Not a leak (the track frees it) and nothing
     * observable changes, but the track's memory is not as it was: allowed here, reported. */
    CHANGE_KEEPS_ROOM("fm_track_parse", "TSV phonemes", 100, open_track, parse_track_tsv,
                      digest_track, close_track),
    CHANGE_KEEPS_ROOM("fm_track_parse", "Rhubarb TSV", 100, open_track, parse_rhubarb_tsv,
                      digest_track, close_track),
    CHANGE_KEEPS_ROOM("fm_track_parse", "Rhubarb JSON", 100, open_track, parse_rhubarb_json,
                      digest_track, close_track),
    CHANGE_KEEPS_ROOM("fm_track_load", "tests/data/track_bob.tsv", 100, open_track, load_track_tsv,
                      digest_track, close_track),
    CHANGE_KEEPS_ROOM("fm_track_load", "tests/data/rhubarb_bob.json", 100, open_track,
                      load_rhubarb_json, digest_track, close_track),
    CHANGE_KEEPS_ROOM("fm_track_parse", "Live Link Face CSV", 100, open_track, parse_live_link,
                      digest_track, close_track),
    CHANGE("fm_face_set_expression", "one added to the set after the face was made", 100,
           open_grown_face, set_new_expression, digest_face, close_grown_face),
    CHANGE("fm_face_set_expressions", "all, one added after the face was made", 100,
           open_grown_face, set_new_expressions, digest_face, close_grown_face),
    CHANGE("fm_face_set_track", "a track keying one added after the face was made", 100,
           open_grown_face, set_speaking_track, digest_face, close_grown_face),
    WRITER("fm_rig_write", "the default rig, expressions and visemes", write_rig),
    WRITER("fm_rig_save", "the default rig, expressions and visemes", save_rig),
    WRITER("fm_obj_write", "the default rig's mesh", write_obj),
    WRITER("fm_obj_save", "the default rig's mesh", save_obj),
};

static const char *const MODE_NAMES[2] = {"n-th fails", "n-th on fail"};

/* Whether a failure's message starts with the function's name or with a file's name or path
 * (the name before the first ':' has a '.' or a '/') and says what ran out. */
static int says_out_of_memory(const row *rw, const fm_error *err)
{
    const char *m = err->message, *colon = strchr(m, ':');
    size_t n = strlen(rw->function);
    int named = strncmp(m, rw->function, n) == 0 && m[n] == ':';
    for (const char *c = m; !named && colon && c < colon; c++)
        named = *c == '.' || *c == '/';
    return named && strstr(m, "out of memory") != NULL;
}

/* The create of a row, with the message of every failure checked too. */
static fm_result make_checked(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    const row *rw = ctx;
    err->message[0] = '\0';
    fm_result r = rw->make(ctx, allocator, made, err);
    if (r != FM_OK && !says_out_of_memory(rw, err))
        fail_msg("%s (%s): failed with %d, message \"%s\"", rw->function, rw->input, (int)r,
                 err->message);
    return r;
}

static long run_make(row *rw, int mode)
{
    fm_test_alloc ta;
    void *made = NULL;
    fm_error err;
    long n = fm_test_fail_each_allocation_mode(&ta, mode, rw->most, make_checked, rw, &made, &err);
    if (err.code != FM_OK)
        fail_msg("%s (%s): success left err->code %d", rw->function, rw->input, (int)err.code);
    rw->destroy(made);
    if (ta.live_blocks != 0 || ta.live_bytes != 0)
        fail_msg("%s (%s): destroying what it made left %ld blocks", rw->function, rw->input,
                 ta.live_blocks);
    return n - 1;
}

/* A change tried with its n-th allocation (or every one from the n-th) failing, for n = 1,
 * 2, ... until it succeeds: each failure must keep the object's state and its memory. */
static long run_change(row *rw, int mode)
{
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    void *object = rw->open(&ta.hooks);
    bytes before = {0};
    rw->digest(object, &before);
    long blocks = ta.live_blocks;
    long long used = ta.live_bytes;
    const char *how = mode == FM_TEST_FAIL_FROM ? "every allocation from" : "allocation";
    long n;
    for (n = 1;; n++) {
        ta.calls = 0;
        ta.fail_at = n;
        ta.persistent = mode == FM_TEST_FAIL_FROM;
        fm_error err;
        err.message[0] = '\0';
        fm_result r = rw->change(object, &err);
        ta.fail_at = 0;
        if (r == FM_OK)
            break;
        if (r != FM_ERR_OUT_OF_MEMORY || err.code != FM_ERR_OUT_OF_MEMORY ||
            !says_out_of_memory(rw, &err))
            fail_msg("%s (%s), %s %ld failing: returned %d (%s)", rw->function, rw->input, how, n,
                     (int)r, err.message);
        int room_kept = rw->keeps_room && ta.live_blocks == blocks && ta.live_bytes > used;
        if (room_kept)
            rw->room_kept++;
        else if (ta.live_blocks != blocks || ta.live_bytes != used)
            fail_msg("%s (%s), %s %ld failing: %ld blocks (%lld bytes) live, %ld (%lld) before",
                     rw->function, rw->input, how, n, ta.live_blocks, ta.live_bytes, blocks, used);
        bytes after = {0};
        rw->digest(object, &after);
        assert_same_bytes(&before, &after, rw->function);
        free(after.data);
        if (n >= rw->most)
            fail_msg("%s (%s): still failing after %ld attempts", rw->function, rw->input, n);
    }
    /* The change took: the state is not what it was (else the row tests nothing). */
    bytes after = {0};
    rw->digest(object, &after);
    if (after.size == before.size && memcmp(after.data, before.data, before.size) == 0)
        fail_msg("%s (%s): the successful change changed nothing", rw->function, rw->input);
    free(after.data);
    free(before.data);
    rw->close(object);
    assert_int_equal(ta.live_blocks, 0);
    assert_true(ta.live_bytes == 0);
    return n - 1;
}

/* A writer over objects whose allocator now fails every call: it must succeed without one. */
static long run_writer(row *rw, int mode)
{
    (void)mode;
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    void *object = rw->open(&ta.hooks);
    ta.calls = 0;
    ta.fail_at = 1;
    ta.persistent = 1;
    fm_error err;
    fm_result r = rw->change(object, &err);
    if (r != FM_OK)
        fail_msg("%s (%s): %s", rw->function, rw->input, err.message);
    if (ta.calls != 0)
        fail_msg("%s (%s): %ld allocations through the objects' allocator", rw->function, rw->input,
                 ta.calls);
    ta.fail_at = 0;
    rw->close(object);
    assert_int_equal(ta.live_blocks, 0);
    return 0;
}

/* The harness itself: FM_TEST_FAIL_ONCE fails only the n-th call, FM_TEST_FAIL_FROM that
 * one and every later one; both count what they hand out. */
static void harness_fails_in_both_modes(void **state)
{
    (void)state;
    for (int mode = FM_TEST_FAIL_ONCE; mode <= FM_TEST_FAIL_FROM; mode++) {
        fm_test_alloc ta;
        fm_test_alloc_init_mode(&ta, 3, mode);
        void *p[6];
        for (int k = 0; k < 6; k++) {
            p[k] = ta.hooks.alloc(ta.hooks.user, 16, 16);
            int should_fail = k + 1 == 3 || (mode == FM_TEST_FAIL_FROM && k + 1 > 3);
            if (should_fail)
                assert_null(p[k]);
            else
                assert_non_null(p[k]);
        }
        assert_int_equal(ta.calls, 6);
        assert_int_equal(ta.live_blocks, mode == FM_TEST_FAIL_FROM ? 2 : 5);
        for (int k = 0; k < 6; k++)
            if (p[k])
                ta.hooks.free(ta.hooks.user, p[k], 16);
        assert_int_equal(ta.live_blocks, 0);
        assert_true(ta.live_bytes == 0);
    }
    /* fm_test_alloc_init is the single-failure mode. */
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 1);
    assert_int_equal(ta.persistent, 0);
}

static void check_row(void **state)
{
    row *rw = *state;
    if (rw->needs_facedata && !W.facedata) {
        print_message("skipped: reference data not found at %s\n", FM_FACEDATA_DIR);
        skip();
    }
    clock_t began = clock();
    for (int mode = FM_TEST_FAIL_ONCE; mode <= FM_TEST_FAIL_FROM; mode++) {
        if (rw->never_allocates)
            rw->points[mode] = run_writer(rw, mode);
        else if (rw->make)
            rw->points[mode] = run_make(rw, mode);
        else
            rw->points[mode] = run_change(rw, mode);
    }
    rw->ran = 1;
    print_message("%-30s %-50s %5ld %5ld %6.0f ms\n", rw->function, rw->input, rw->points[0],
                  rw->points[1], (double)(clock() - began) * 1000.0 / CLOCKS_PER_SEC);
    if (rw->room_kept)
        print_message("  (%ld of these failures kept room the call had grown)\n", rw->room_kept);
    /* Everything but a writer allocates, so has at least one point to fail at. */
    if (!rw->never_allocates)
        assert_above(rw->points[FM_TEST_FAIL_ONCE], 0);
}

/* The failure points per function and mode, and in all. */
static void summary(void **state)
{
    (void)state;
    long total[2] = {0, 0};
    int rows = 0, skipped = 0;
    print_message("%-30s %5s %5s  (failure points: %s, %s)\n", "function", "once", "from",
                  MODE_NAMES[0], MODE_NAMES[1]);
    for (size_t i = 0; i < COUNT_OF(ROWS); i++) {
        if (!ROWS[i].ran) {
            skipped++;
            continue;
        }
        /* One line per function: its rows summed. */
        int first = 1;
        for (size_t j = 0; j < i; j++)
            if (ROWS[j].ran && strcmp(ROWS[j].function, ROWS[i].function) == 0)
                first = 0;
        if (first) {
            long sum[2] = {0, 0};
            int inputs = 0;
            for (size_t j = i; j < COUNT_OF(ROWS); j++)
                if (ROWS[j].ran && strcmp(ROWS[j].function, ROWS[i].function) == 0) {
                    sum[0] += ROWS[j].points[0];
                    sum[1] += ROWS[j].points[1];
                    inputs++;
                }
            print_message("%-30s %5ld %5ld  (%d input%s)\n", ROWS[i].function, sum[0], sum[1],
                          inputs, inputs == 1 ? "" : "s");
        }
        total[0] += ROWS[i].points[0];
        total[1] += ROWS[i].points[1];
        rows++;
    }
    print_message("%-30s %5ld %5ld  (%d rows, %d skipped; %ld failed calls checked)\n", "total",
                  total[0], total[1], rows, skipped, total[0] + total[1]);
    assert_int_equal(rows + skipped, (int)COUNT_OF(ROWS));
}

/* One test per row (its name the function and input), between the harness check and the
 * summary. */
int main(void)
{
    struct CMUnitTest tests[COUNT_OF(ROWS) + 2];
    static char names[COUNT_OF(ROWS)][160];
    memset(tests, 0, sizeof tests);
    tests[0].name = "harness_fails_in_both_modes";
    tests[0].test_func = harness_fails_in_both_modes;
    for (size_t i = 0; i < COUNT_OF(ROWS); i++) {
        snprintf(names[i], sizeof names[i], "%s: %s", ROWS[i].function, ROWS[i].input);
        tests[i + 1].name = names[i];
        tests[i + 1].test_func = check_row;
        tests[i + 1].initial_state = &ROWS[i];
    }
    tests[COUNT_OF(ROWS) + 1].name = "summary";
    tests[COUNT_OF(ROWS) + 1].test_func = summary;
    return _cmocka_run_group_tests("test_alloc_failures", tests, COUNT_OF(tests), group_setup,
                                   group_teardown);
}
