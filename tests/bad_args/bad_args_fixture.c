#include "bad_args_fixture.h"

#include <stdio.h>
#include <string.h>

/* What a failed call must leave as it was in the objects it was given (or could reach). */
typedef struct bad_state {
    float activations[BAD_MAX_CHANNELS];
    float speech[BAD_MAX_CHANNELS];
    float keyed[BAD_MAX_CHANNELS];
    float presence;
    fm_face_info face;
    fm_track_info track;
    fm_expressions_info expressions;
} bad_state;

static char sentinel_byte;

void *bad_sentinel(void)
{
    return &sentinel_byte;
}

int32_t bad_write_sink(void *user, const void *data, size_t size)
{
    (void)data;
    if (user)
        *(size_t *)user += size;
    return 0;
}

static void check(fm_result r, const fm_error *err, const char *what)
{
    if (r != FM_OK)
        fail_msg("fixture: %s failed: %s", what, err->message);
}

static char *out_path(char *buf, size_t size, const char *name)
{
    snprintf(buf, size, "%s/bad_args_%s", FM_TEST_OUT_DIR, name);
    return buf;
}

static void write_file(const char *path, const char *text)
{
    FILE *file = fopen(path, "wb");
    if (!file || fputs(text, file) < 0 || fclose(file) != 0)
        fail_msg("fixture: cannot write %s", path);
}

/* The rig file's text, written once per run (freed at exit by the system). */
static char *rig_text;
static size_t rig_text_size;

/* The fixture rig's GLB, read once per run from the file fm_gltf_save wrote. */
static unsigned char *gltf_data;
static size_t gltf_size;

static unsigned char *read_whole(const char *path, size_t *size)
{
    FILE *file = fopen(path, "rb");
    unsigned char *data = NULL;
    long n = -1;
    if (file && fseek(file, 0, SEEK_END) == 0 && (n = ftell(file)) > 0 &&
        fseek(file, 0, SEEK_SET) == 0 && (data = malloc((size_t)n)) != NULL &&
        fread(data, 1, (size_t)n, file) != (size_t)n) {
        free(data);
        data = NULL;
    }
    if (file)
        fclose(file);
    if (!data)
        fail_msg("fixture: cannot read back %s", path);
    *size = (size_t)n;
    return data;
}

static int32_t grow_sink(void *user, const void *data, size_t size)
{
    (void)user;
    char *grown = realloc(rig_text, rig_text_size + size + 1);
    if (!grown)
        return 1;
    memcpy(grown + rig_text_size, data, size);
    rig_text = grown;
    rig_text_size += size;
    grown[rig_text_size] = '\0';
    return 0;
}

/* The files the loaders read and the savers write, named once per run. */
static void name_files(bad_fixture *f)
{
    static char rig[1024], muscle[1024], table[1024], obj_save[1024], rig_save[1024];
    static char gltf_save[1024], gltf[1024], wav[1024];
    /* RIFF/WAVE, fmt: PCM, 1 channel, 8000 Hz, 16000 bytes/s, align 2, 16 bits; data: 4. */
    static const unsigned char wav_bytes[] = {
        'R', 'I', 'F', 'F', 44, 0, 0, 0, 'W', 'A', 'V', 'E', 'f', 'm', 't', ' ', 16, 0, 0, 0,
        1, 0, 1, 0, 0x40, 0x1f, 0, 0, 0x80, 0x3e, 0, 0, 2, 0, 16, 0, 'd', 'a', 't', 'a', 8, 0,
        0, 0, 0, 0, 0, 0x40, 0, 0xc0, 0xff, 0x7f};
    static int written;
    f->obj_path = FM_TEST_DATA_DIR "/obj_cube_groups.obj";
    f->track_path = FM_TEST_DATA_DIR "/track_bob.tsv";
    f->faceline_path = FM_TEST_DATA_DIR "/waters_small_faceline.dat";
    f->index_path = FM_TEST_DATA_DIR "/waters_small_index.dat";
    f->rig_path = out_path(rig, sizeof rig, "rig.json");
    f->muscle_path = out_path(muscle, sizeof muscle, "muscle.dat");
    f->table_path = out_path(table, sizeof table, "expressions.dat");
    f->obj_save_path = out_path(obj_save, sizeof obj_save, "saved.obj");
    f->rig_save_path = out_path(rig_save, sizeof rig_save, "saved_rig.json");
    f->gltf_save_path = out_path(gltf_save, sizeof gltf_save, "saved_face.glb");
    f->gltf_path = out_path(gltf, sizeof gltf, "face.glb");
    f->wav_path = out_path(wav, sizeof wav, "four.wav");
    f->wav_data = wav_bytes;
    f->wav_size = sizeof wav_bytes;
    if (!written) {
        FILE *w = fopen(f->wav_path, "wb");
        if (!w || fwrite(wav_bytes, 1, sizeof wav_bytes, w) != sizeof wav_bytes || fclose(w))
            fail_msg("fixture: cannot write %s", f->wav_path);
        write_file(f->muscle_path, "1\nm\n0 0 1\n0 0 0\n0.1 2 45 1\n");
        write_file(f->table_path, "2\nSmile\nx 1\nFrown\nx -1\n");
        written = 1;
    }
    f->obj_text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    f->obj_text_size = strlen(f->obj_text);
    /* After the fixture track's phoneme, which ends at -0.8 s. */
    f->track_text = "5.0 5.1 AA\n";
    f->track_text_size = strlen(f->track_text);
}

static void open_inputs(bad_fixture *f)
{
    bad_inputs *in = &f->in;
    const fm_allocator *a = &f->alloc.hooks;
    static const float triangle[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};

    memcpy(in->triangle, triangle, sizeof triangle);
    fm_mesh_desc_default(&in->mesh_desc);
    in->mesh_desc.vertex_count = 3;
    in->mesh_desc.positions = in->triangle;
    in->mesh_desc.polygon_count = 1;
    static const uint32_t corners[3] = {0, 1, 2};
    in->mesh_desc.indices = corners;
    in->mesh_desc.index_count = 3;
    in->mesh_desc.allocator = a;
    in->group_vertices[0] = 0;
    in->group_vertices[1] = 2;
    in->group = (fm_vertex_group_desc){"g", in->group_vertices, NULL, 2};
    in->landmark = (fm_landmark_desc){"l", 1};
    in->mesh_desc.groups = &in->group;
    in->mesh_desc.group_count = 1;
    in->mesh_desc.landmarks = &in->landmark;
    in->mesh_desc.landmark_count = 1;
    in->group_unnamed = in->group;
    in->group_unnamed.name = NULL;
    in->group_no_vertices = in->group;
    in->group_no_vertices.vertices = NULL;
    in->landmark_unnamed = in->landmark;
    in->landmark_unnamed.name = NULL;
    in->mesh_desc_group_unnamed = in->mesh_desc;
    in->mesh_desc_group_unnamed.groups = &in->group_unnamed;
    in->mesh_desc_group_no_vertices = in->mesh_desc;
    in->mesh_desc_group_no_vertices.groups = &in->group_no_vertices;
    in->mesh_desc_landmark_unnamed = in->mesh_desc;
    in->mesh_desc_landmark_unnamed.landmarks = &in->landmark_unnamed;
    in->mesh_desc_stride_11 = in->mesh_desc;
    in->mesh_desc_stride_11.position_stride = 11;
    in->mesh_desc_stride_14 = in->mesh_desc;
    in->mesh_desc_stride_14.position_stride = 14;
    in->mesh_desc_misaligned = in->mesh_desc;
    memcpy((char *)in->triangle_moved + 2, triangle, sizeof triangle);
    in->mesh_desc_misaligned.positions =
        (const float *)(const void *)((char *)in->triangle_moved + 2);

    fm_muscle_desc_default(&in->muscle, FM_MUSCLE_LINEAR);
    in->muscle.name = "bad_args_muscle";
    memcpy(in->muscle.origin, in->rest, sizeof in->muscle.origin);
    memcpy(in->muscle.target, in->rest, sizeof in->muscle.target);
    in->muscle.target[1] += 0.01f;
    in->muscle.radius = 0.05f;
    in->muscle_small = in->muscle;
    in->muscle_small.struct_size = 2;
    fm_muscles_desc_default(&in->muscles_desc);
    in->muscles_desc.muscles = &in->muscle;
    in->muscles_desc.muscle_count = 1;
    in->muscles_desc.allocator = a;
    in->muscles_desc_small_muscle = in->muscles_desc;
    in->muscles_desc_small_muscle.muscles = &in->muscle_small;
    in->muscle_unnamed = in->muscle;
    in->muscle_unnamed.name = NULL;
    in->muscles_desc_unnamed = in->muscles_desc;
    in->muscles_desc_unnamed.muscles = &in->muscle_unnamed;

    in->unit_muscles[0] = in->muscle_name;
    in->unit_weights[0] = 1.0f;
    fm_action_unit_desc_default(&in->unit);
    in->unit.name = "bad_args_unit";
    in->unit.channel_count = 1;
    in->unit.muscles = in->unit_muscles;
    in->unit.weights = in->unit_weights;
    in->unit_small = in->unit;
    in->unit_small.struct_size = 2;
    fm_rig_desc_default(&in->rig_desc);
    in->rig_desc.muscles = f->muscles;
    in->rig_desc.action_units = &in->unit;
    in->rig_desc.action_unit_count = 1;
    in->rig_desc.allocator = a;
    in->rig_desc_small_unit = in->rig_desc;
    in->rig_desc_small_unit.action_units = &in->unit_small;
    in->unit_unnamed = in->unit;
    in->unit_unnamed.name = NULL;
    in->unit_no_muscles = in->unit;
    in->unit_no_muscles.muscles = NULL;
    in->unit_no_weights = in->unit;
    in->unit_no_weights.weights = NULL;
    in->unit_null_muscles[0] = NULL;
    in->unit_null_muscle = in->unit;
    in->unit_null_muscle.muscles = in->unit_null_muscles;
    in->rig_desc_unit_unnamed = in->rig_desc;
    in->rig_desc_unit_unnamed.action_units = &in->unit_unnamed;
    in->rig_desc_unit_no_muscles = in->rig_desc;
    in->rig_desc_unit_no_muscles.action_units = &in->unit_no_muscles;
    in->rig_desc_unit_no_weights = in->rig_desc;
    in->rig_desc_unit_no_weights.action_units = &in->unit_no_weights;
    in->rig_desc_unit_null_muscle = in->rig_desc;
    in->rig_desc_unit_null_muscle.action_units = &in->unit_null_muscle;

    fm_builtin_face_desc_default(&in->builtin_face_desc);
    in->builtin_face_desc.detail = 1;
    in->builtin_face_desc.allocator = a;
    fm_default_rig_desc_default(&in->default_rig_desc);
    in->default_rig_desc.detail = 1;
    in->default_rig_desc.allocator = a;
    fm_landmark_rig_desc_default(&in->landmark_rig_desc);
    in->landmark_rig_desc.allocator = a;
    fm_mesh_prepare_desc_default(&in->prepare_desc);
    in->prepare_desc.allocator = a;
    in->nose_tip.name = "nose_tip";
    if (fm_mesh_find_landmark(f->mesh, "nose_tip", &in->nose_tip.vertex) != FM_OK)
        fail_msg("fixture: the built-in face has no nose_tip");
    in->landmark_rig_desc.landmarks = &in->nose_tip;
    in->landmark_rig_desc.landmark_count = 1;
    in->prepare_desc.landmarks = &in->nose_tip;
    in->prepare_desc.landmark_count = 1;
    fm_obj_read_desc_default(&in->obj_read_desc);
    in->obj_read_desc.allocator = a;
    fm_waters_desc_default(&in->waters_desc);
    in->waters_desc.allocator = a;

    in->expression_units[0] = "AU12";
    in->expression_values[0] = 0.5f;
    fm_expression_desc_default(&in->expression);
    in->expression.name = "bad_args_expression";
    in->expression.count = 1;
    in->expression.action_units = in->expression_units;
    in->expression.values = in->expression_values;
    in->expression_small = in->expression;
    in->expression_small.struct_size = 2;
    in->expression_null_units[0] = NULL;
    in->expression_null_unit = in->expression;
    in->expression_null_unit.action_units = in->expression_null_units;
    fm_expressions_desc_default(&in->expressions_desc);
    in->expressions_desc.expressions = &in->expression;
    in->expressions_desc.expression_count = 1;
    in->expressions_desc.allocator = a;
    in->expressions_desc_small_expression = in->expressions_desc;
    in->expressions_desc_small_expression.expressions = &in->expression_small;
    in->expressions_desc_small_expression.expression_count = 1;

    fm_viseme_desc_default(&in->viseme);
    in->viseme.name = "PP";
    in->viseme_small = in->viseme;
    in->viseme_small.struct_size = 2;
    fm_phonemes_desc_default(&in->phonemes_desc);
    in->phonemes_desc.visemes = &in->viseme;
    in->phonemes_desc.viseme_count = 1;
    in->phonemes_desc.allocator = a;
    in->phonemes_desc_small_viseme = in->phonemes_desc;
    in->phonemes_desc_small_viseme.visemes = &in->viseme_small;
    in->viseme_unnamed = in->viseme;
    in->viseme_unnamed.name = NULL;
    in->viseme_no_units = in->viseme;
    in->viseme_no_units.count = 1;
    in->phonemes_desc_viseme_unnamed = in->phonemes_desc;
    in->phonemes_desc_viseme_unnamed.visemes = &in->viseme_unnamed;
    in->phonemes_desc_viseme_no_units = in->phonemes_desc;
    in->phonemes_desc_viseme_no_units.visemes = &in->viseme_no_units;

    fm_track_desc_default(&in->track_desc);
    in->track_desc.expressions = f->expressions;
    in->track_desc.allocator = a;
    fm_rig_file_desc_default(&in->rig_file_desc);
    in->rig_file_desc.allocator = a;
    fm_face_desc_default(&in->face_desc);
    in->face_desc.rig = f->rig;
    in->face_desc.expressions = f->expressions;
    in->face_desc.allocator = a;
    fm_gltf_desc_default(&in->gltf_desc);
    in->gltf_desc.allocator = a;
    fm_gltf_read_desc_default(&in->gltf_read_desc);
    in->gltf_read_desc.allocator = a;
    fm_solver_desc_default(&in->solver_desc);
    in->solver_desc.allocator = a;
    fm_audio_desc_default(&in->audio_desc);
    in->audio_desc.allocator = a;
    fm_idle_desc_default(&in->idle_desc);
    in->idle_desc.allocator = a;
    const float ahead[3] = {0.02f, 0.01f, 0.5f}, broken[3] = {0.0f, NAN, 0.5f};
    memcpy(in->look_target, ahead, sizeof ahead);
    memcpy(in->nan_target, broken, sizeof broken);
}

static void open_outputs(bad_fixture *f)
{
    bad_outputs *o = &f->out;
    memset(o, 0, sizeof *o);
#define SIZED(field) o->field.struct_size = sizeof o->field
    SIZED(mesh_info);
    SIZED(muscles_info);
    SIZED(rig_info);
    SIZED(rig_report);
    SIZED(expressions_info);
    SIZED(phonemes_info);
    SIZED(track_info);
    SIZED(face_info);
    SIZED(table_info);
    SIZED(prepare_info);
    SIZED(muscle);
    SIZED(action_unit);
    SIZED(expression);
    SIZED(viseme);
    SIZED(arkit_shape);
    SIZED(solver_info);
    SIZED(audio_info);
    SIZED(idle_info);
    SIZED(solve_report);
#undef SIZED
}

static void fixture_open(bad_fixture *f)
{
    memset(f, 0, sizeof *f);
    fm_test_alloc_init(&f->alloc, 0);
    const fm_allocator *a = &f->alloc.hooks;
    fm_error err;
    name_files(f);

    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    rd.detail = 1;
    rd.allocator = a;
    check(fm_rig_create_default(&rd, &f->rig, &err), &err, "the default rig");
    fm_rig_info ri = fm_test_rig_info(f->rig);
    f->mesh = ri.mesh;
    f->muscles = ri.muscles;
    f->vertex_count = ri.vertex_count;
    f->muscle_count = ri.muscle_count;
    f->unit_count = ri.action_unit_count;
    if (f->vertex_count * 3 + 8 > BAD_MAX_FLOATS || f->muscle_count > BAD_MAX_CHANNELS ||
        f->unit_count > BAD_MAX_CHANNELS)
        fail_msg("fixture: the default rig outgrew the test's buffers");
    check(fm_mesh_get_positions(f->mesh, f->in.rest, 12), &err, "the rest positions");
    fm_muscle_desc first;
    fm_muscle_desc_default(&first, FM_MUSCLE_LINEAR);
    check(fm_muscles_get_muscle(f->muscles, 0, &first, NULL), &err, "the first muscle");
    f->in.muscle_name = first.name;

    fm_expressions_desc ed;
    fm_expressions_desc_default(&ed);
    ed.allocator = a;
    check(fm_expressions_create(f->rig, &ed, &f->expressions, &err), &err, "the expressions");
    f->expression_count = fm_test_expressions_info(f->expressions).expression_count;
    if (f->expression_count > BAD_MAX_CHANNELS)
        fail_msg("fixture: too many expressions for the test's buffers");
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    pd.allocator = a;
    check(fm_phonemes_create(f->rig, &pd, &f->phonemes, &err), &err, "the visemes");
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = f->expressions;
    td.allocator = a;
    check(fm_track_create(f->phonemes, &td, &f->track, &err), &err, "the track");
    check(fm_track_add_phoneme(f->track, -1.0, -0.8, 1, 1.0f, &err), &err, "a phoneme");
    check(fm_track_add_expression_key(f->track, 0.25, "smile", 0.5f, &err), &err, "a key");
    check(fm_track_add_arkit_frame(f->track, 0.1, f->in.zeros, FM_ARKIT_SHAPE_COUNT, &err), &err,
          "an ARKit frame");
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = f->rig;
    fd.expressions = f->expressions;
    fd.allocator = a;
    check(fm_face_create(&fd, &f->face, &err), &err, "the face");
    /* Not at rest, so that a call that wrongly resets the face shows. */
    check(fm_face_set_expression(f->face, "smile", 0.5f, &err), &err, "a smile");
    check(fm_face_get_activations(f->face, f->in.activations, f->muscle_count), &err,
          "the activations");
    fm_waters_desc wd;
    fm_waters_desc_default(&wd);
    wd.allocator = a;
    check(fm_waters_load_expressions(f->table_path, 1, &wd, &f->table, &err), &err,
          "the activation table");
    fm_solver_desc sd;
    fm_solver_desc_default(&sd);
    sd.allocator = a;
    check(fm_solver_create(f->rig, &sd, &f->solver, &err), &err, "the solver");
    fm_idle_desc id;
    fm_idle_desc_default(&id);
    id.seed = 1;
    id.allocator = a;
    check(fm_idle_create(f->rig, &id, &f->idle, &err), &err, "the idle generator");
    fm_audio_desc ad;
    fm_audio_desc_default(&ad);
    ad.allocator = a;
    check(fm_audio_parse(f->wav_data, f->wav_size, "four.wav", &ad, &f->audio, &err), &err,
          "the audio");
    if (!rig_text) {
        check(fm_rig_write(f->rig, NULL, NULL, NULL, grow_sink, NULL, &err), &err, "the rig file");
        write_file(f->rig_path, rig_text);
    }
    f->rig_text = rig_text;
    f->rig_text_size = rig_text_size;
    if (!gltf_data) {
        check(fm_gltf_save(f->rig, NULL, f->gltf_path, &err), &err, "the GLB file");
        gltf_data = read_whole(f->gltf_path, &gltf_size);
    }
    f->gltf_data = gltf_data;
    f->gltf_size = gltf_size;
    open_inputs(f);
    open_outputs(f);
    f->out_before = malloc(sizeof *f->out_before);
    f->state_before = malloc(sizeof(bad_state));
    f->state_after = malloc(sizeof(bad_state));
    if (!f->out_before || !f->state_before || !f->state_after)
        fail_msg("fixture: out of memory");
}

static int fixture_close(bad_fixture *f)
{
    fm_solver_destroy(f->solver);
    fm_audio_destroy(f->audio);
    fm_idle_destroy(f->idle);
    fm_face_destroy(f->face);
    fm_track_destroy(f->track);
    fm_phonemes_destroy(f->phonemes);
    fm_expressions_destroy(f->expressions);
    fm_activation_table_destroy(f->table);
    fm_rig_destroy(f->rig);
    free(f->out_before);
    free(f->state_before);
    free(f->state_after);
    if (f->alloc.live_blocks != 0) {
        print_error("%ld blocks still allocated after the fixture was closed\n",
                    f->alloc.live_blocks);
        return -1;
    }
    return 0;
}

int bad_fixture_setup(void **state)
{
    static bad_fixture *f;
    if (!f)
        f = calloc(1, sizeof *f);
    if (!f)
        return -1;
    fixture_open(f);
    *state = f;
    return 0;
}

int bad_fixture_teardown(void **state)
{
    return fixture_close(*state);
}

void bad_fixture_reopen(bad_fixture *f)
{
    if (fixture_close(f) != 0)
        fail_msg("fixture: a call leaked");
    fixture_open(f);
}

static void capture(bad_fixture *f, unsigned char *buf)
{
    bad_state *s = (bad_state *)(void *)buf;
    memset(s, 0, sizeof *s);
    s->face.struct_size = sizeof s->face;
    s->track.struct_size = sizeof s->track;
    s->expressions.struct_size = sizeof s->expressions;
    fm_result r = fm_face_get_activations(f->face, s->activations, f->muscle_count);
    r |= fm_face_get_info(f->face, &s->face);
    r |= fm_track_get_info(f->track, &s->track);
    r |= fm_expressions_get_info(f->expressions, &s->expressions);
    r |= fm_track_evaluate(f->track, -0.9, s->speech, f->unit_count, &s->presence);
    if (s->expressions.expression_count <= BAD_MAX_CHANNELS)
        r |= fm_track_evaluate_expressions(f->track, 0.25, s->keyed,
                                           s->expressions.expression_count);
    if (r != FM_OK)
        fail_msg("fixture: the objects' state cannot be read (%d)", r);
}

void bad_before(bad_fixture *f, fm_error *err)
{
    memcpy(f->out_before, &f->out, sizeof f->out);
    capture(f, f->state_before);
    f->live_blocks_before = f->alloc.live_blocks;
    if (err) {
        err->code = 12345;
        err->line = err->column = 77;
        strcpy(err->message, "stale");
    }
}

static size_t first_difference(const void *a, const void *b, size_t size)
{
    const unsigned char *x = a, *y = b;
    size_t i = 0;
    while (i < size && x[i] == y[i])
        i++;
    return i;
}

void bad_after(bad_fixture *f, const char *fn, const char *what, fm_result r, fm_result want,
               fm_error *err)
{
    if (want == BAD_ANY_FAILURE) {
        if (r >= 0)
            fail_msg("%s with %s: returned %d, expected a failure", fn, what, r);
        want = r;
    }
    if (r != want)
        fail_msg("%s with %s: returned %d (%s), expected %d (%s); err: %s", fn, what, r,
                 fm_result_string(r), want, fm_result_string(want), err ? err->message : "-");
    if (want < 0 || want == BAD_NOOP) {
        if (memcmp(f->out_before, &f->out, sizeof f->out) != 0)
            fail_msg("%s with %s: failed, yet wrote an output (byte %zu of the outputs)", fn,
                     what, first_difference(f->out_before, &f->out, sizeof f->out));
        capture(f, f->state_after);
        if (memcmp(f->state_before, f->state_after, sizeof(bad_state)) != 0)
            fail_msg("%s with %s: failed, yet changed an object it was given", fn, what);
        if (f->alloc.live_blocks != f->live_blocks_before)
            fail_msg("%s with %s: failed, yet %ld blocks more are allocated", fn, what,
                     f->alloc.live_blocks - f->live_blocks_before);
    }
    if (err && want < 0) {
        size_t n = strlen(fn);
        if (err->code != r)
            fail_msg("%s with %s: returned %d, but err->code is %d", fn, what, r, err->code);
        if (strncmp(err->message, fn, n) != 0 || err->message[n] != ':')
            fail_msg("%s with %s: the message does not start with \"%s:\": \"%s\"", fn, what,
                     fn, err->message);
    } else if (err && want == FM_OK) {
        if (err->code != FM_OK || err->message[0] != '\0')
            fail_msg("%s with %s: succeeded, but err says %d \"%s\"", fn, what, err->code,
                     err->message);
    }
}

void bad_check_made(const char *fn, const char *what, fm_result r, const void *made)
{
    if (r != FM_OK && made != NULL)
        fail_msg("%s with %s: failed, but left %s in its out pointer", fn, what,
                 made == bad_sentinel() ? "what was there" : "an object");
    if (r == FM_OK && (made == NULL || made == bad_sentinel()))
        fail_msg("%s with %s: succeeded without making an object", fn, what);
}

void bad_check_string(const char *fn, const char *what, const char *got, const char *want)
{
    if (got == want)
        return;
    if (!got || !want || strcmp(got, want) != 0)
        fail_msg("%s with %s: gave \"%s\", expected \"%s\"", fn, what, got ? got : "(NULL)",
                 want ? want : "(NULL)");
}
