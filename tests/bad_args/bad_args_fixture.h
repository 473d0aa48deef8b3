/* The objects, descriptors and buffers that test_bad_args (written by bad_args.py from
 * bad_args.rules) passes as valid arguments, and the checks it makes around every call. */
#ifndef BAD_ARGS_FIXTURE_H
#define BAD_ARGS_FIXTURE_H

/* The experimental functions are tested too. */
#define FM_EXPERIMENTAL 1

#include <math.h>
#include <string.h>

#include "fm_test.h"

/* Results of the calls of void functions, beside the fm_result codes (which are <= 0):
 * BAD_NOOP: a void call given NULL, which must change nothing; BAD_VOID: a void call given
 * valid arguments, which may change what it is for; BAD_ANY_FAILURE: any failure code (with
 * several arguments bad at once, which one is reported is not promised). BAD_NO_SUCH_PARAMETER
 * never comes, so a rule naming a parameter the function lacks fails. */
enum { BAD_NOOP = 1, BAD_VOID = 2, BAD_NO_SUCH_PARAMETER = 3, BAD_ANY_FAILURE = 4 };

/* Enough floats for x, y, z of every vertex of the fixture's mesh, plus room to misalign. */
#define BAD_MAX_FLOATS (2048 * 3 + 8)
#define BAD_MAX_CHANNELS 512

/* Everything a call may write: compared byte for byte before and after a call that fails. */
typedef struct bad_outputs {
    fm_mesh_info mesh_info;
    fm_muscles_info muscles_info;
    fm_rig_info rig_info;
    fm_rig_report rig_report;
    fm_expressions_info expressions_info;
    fm_phonemes_info phonemes_info;
    fm_track_info track_info;
    fm_face_info face_info;
    fm_activation_table_info table_info;
    fm_mesh_prepare_info prepare_info;
    fm_solver_info solver_info;
    fm_solve_report solve_report;
    fm_audio_info audio_info;
    fm_idle_info idle_info;
    fm_idle_blink idle_blink;
    /* Descriptors filled by queries and by the _default functions. */
    fm_mesh_desc mesh_desc;
    fm_mesh_prepare_desc prepare_desc;
    fm_obj_read_desc obj_read_desc;
    fm_muscle_desc muscle;
    fm_muscles_desc muscles_desc;
    fm_waters_desc waters_desc;
    fm_builtin_face_desc builtin_face_desc;
    fm_action_unit_desc action_unit;
    fm_rig_desc rig_desc;
    fm_default_rig_desc default_rig_desc;
    fm_landmark_rig_desc landmark_rig_desc;
    fm_expression_desc expression;
    fm_expressions_desc expressions_desc;
    fm_viseme_desc viseme;
    fm_phonemes_desc phonemes_desc;
    fm_track_desc track_desc;
    fm_rig_file_desc rig_file_desc;
    fm_face_desc face_desc;
    fm_vertex_group_desc group;
    fm_landmark_desc landmark;
    fm_timed_phoneme timed_phoneme;
    fm_arkit_shape arkit_shape;
    fm_gltf_desc gltf_desc;
    fm_gltf_read_desc gltf_read_desc;
    fm_solver_desc solver_desc;
    fm_audio_desc audio_desc;
    fm_idle_desc idle_desc;
    /* Single values and pointers into objects. */
    uint32_t index, count;
    int32_t owned;
    int32_t reached;
    float weight, presence;
    const char *name;
    const float *values;
    const fm_landmark_desc *landmarks;
    size_t written;
    /* Buffers: positions, normals, activations, action unit and expression values. */
    float a[BAD_MAX_FLOATS];
    float b[BAD_MAX_FLOATS];
    float channels[BAD_MAX_CHANNELS];
} bad_outputs;

/* What the calls read: valid descriptors, values and texts. */
typedef struct bad_inputs {
    fm_mesh_desc mesh_desc;
    float triangle[9];
    uint32_t group_vertices[2];
    fm_vertex_group_desc group, group_unnamed, group_no_vertices;
    fm_landmark_desc landmark, landmark_unnamed;
    fm_mesh_desc mesh_desc_group_unnamed, mesh_desc_group_no_vertices;
    fm_mesh_desc mesh_desc_landmark_unnamed;
    fm_mesh_desc mesh_desc_stride_11, mesh_desc_stride_14, mesh_desc_misaligned;
    float triangle_moved[10];
    fm_muscle_desc muscle, muscle_small;
    fm_muscle_desc muscle_unnamed;
    fm_muscles_desc muscles_desc, muscles_desc_small_muscle, muscles_desc_unnamed;
    fm_rig_desc rig_desc, rig_desc_small_unit;
    fm_rig_desc rig_desc_unit_unnamed, rig_desc_unit_no_muscles, rig_desc_unit_no_weights;
    fm_rig_desc rig_desc_unit_null_muscle;
    fm_action_unit_desc unit, unit_small, unit_unnamed, unit_no_muscles, unit_no_weights;
    fm_action_unit_desc unit_null_muscle;
    const char *unit_null_muscles[1];
    const char *unit_muscles[1];
    float unit_weights[1];
    fm_builtin_face_desc builtin_face_desc;
    fm_default_rig_desc default_rig_desc;
    fm_landmark_rig_desc landmark_rig_desc;
    fm_mesh_prepare_desc prepare_desc;
    fm_obj_read_desc obj_read_desc;
    fm_waters_desc waters_desc;
    fm_expression_desc expression, expression_small, expression_null_unit;
    const char *expression_null_units[1];
    const char *expression_units[1];
    float expression_values[1];
    fm_expressions_desc expressions_desc, expressions_desc_small_expression;
    fm_viseme_desc viseme, viseme_small, viseme_unnamed, viseme_no_units;
    fm_phonemes_desc phonemes_desc, phonemes_desc_small_viseme;
    fm_phonemes_desc phonemes_desc_viseme_unnamed, phonemes_desc_viseme_no_units;
    fm_landmark_desc nose_tip; /* the mesh's own, given again */
    fm_track_desc track_desc;
    fm_rig_file_desc rig_file_desc;
    fm_face_desc face_desc;
    fm_gltf_desc gltf_desc;
    fm_gltf_read_desc gltf_read_desc;
    fm_solver_desc solver_desc;
    fm_audio_desc audio_desc;
    fm_idle_desc idle_desc;
    float look_target[3], nan_target[3]; /* a point ahead of the face, and one with a NaN */
    float rest[BAD_MAX_FLOATS];           /* the mesh's rest positions, packed */
    float zeros[BAD_MAX_CHANNELS];        /* activations, unit values, weights: all 0 */
    float activations[BAD_MAX_CHANNELS];  /* the face's own, as fm_face_get_activations */
    const char *muscle_name;              /* the rig's first muscle */
} bad_inputs;

/* One valid object of every opaque type, over the default rig at detail 1, all made through
 * the counting allocator, which the descriptors above pass on too. */
typedef struct bad_fixture {
    fm_test_alloc alloc;
    fm_rig *rig;
    const fm_mesh *mesh;
    const fm_muscles *muscles;
    fm_expressions *expressions;
    fm_phonemes *phonemes;
    fm_track *track;
    fm_face *face;
    fm_activation_table *table;
    fm_solver *solver; /* over the rig's action units, every vertex */
    fm_audio *audio;   /* read from wav_data */
    fm_idle *idle;     /* over the rig, seed 1 */
    uint32_t vertex_count, muscle_count, unit_count, expression_count;
    fm_error err;
    bad_inputs in;
    bad_outputs out;
    /* Files (written once per run) and texts in memory. */
    const char *obj_path, *rig_path, *track_path, *faceline_path, *index_path, *muscle_path;
    const char *table_path, *obj_save_path, *rig_save_path, *gltf_save_path, *gltf_path;
    const char *obj_text, *track_text;
    const char *rig_text;
    size_t obj_text_size, track_text_size, rig_text_size;
    const unsigned char *gltf_data; /* the fixture rig's GLB, also written to gltf_path */
    size_t gltf_size;
    const unsigned char *wav_data; /* four 16-bit samples at 8 kHz, also written to wav_path */
    size_t wav_size;
    const char *wav_path;
    /* Kept by bad_before for bad_after. */
    bad_outputs *out_before;
    unsigned char *state_before, *state_after;
    long live_blocks_before;
} bad_fixture;

int bad_fixture_setup(void **state);
int bad_fixture_teardown(void **state);
/* Closes and opens the fixture again, for a call that changed it. */
void bad_fixture_reopen(bad_fixture *f);

/* An address no call may write through and none may leave in an out pointer. */
void *bad_sentinel(void);
/* A text sink that counts bytes in *(size_t *)user (user may be NULL). */
int32_t bad_write_sink(void *user, const void *data, size_t size);

/* Around every call: bad_before keeps the outputs, the objects' state and the live blocks and
 * fills err (may be NULL) with a stale failure; bad_after fails the test unless r is want and,
 * for a failure or a void call given NULL, nothing changed, nothing leaked and err (if given)
 * says why, starting with the function's name; for a success err must say FM_OK and "". */
void bad_before(bad_fixture *f, fm_error *err);
void bad_after(bad_fixture *f, const char *fn, const char *what, fm_result r, fm_result want,
               fm_error *err);
/* An object out pointer after the call: NULL on failure, a real object on success. */
void bad_check_made(const char *fn, const char *what, fm_result r, const void *made);
/* A returned string against the one expected (either may be NULL). */
void bad_check_string(const char *fn, const char *what, const char *got, const char *want);

#endif
