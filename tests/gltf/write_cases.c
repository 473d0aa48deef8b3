/* Writes the glTF files the readback and the validator check, and the library's own frames to
 * compare them with.
 *
 *   gltf_write_cases OUT_DIR [--reference-only]
 *
 * The files (see CASES below) bake the default rig in both forms, as GLB, as .gltf + .bin and as
 * .gltf with a data: URI, with each kind of target and with animations. reference.json says
 * what each file holds and lists the poses and animation samples; reference.bin holds, for each,
 * the positions fm_face_evaluate gives for the same inputs (x, y, z float32 little-endian per
 * vertex), at the float offset the JSON names; for the rest pose and the poses (not the
 * animation samples) the unit normals of fm_face_evaluate_normals follow them. OUT_DIR is made if missing. --reference-only
 * writes only the reference. Exit status 0, or 1 with the library's message. */
#define _POSIX_C_SOURCE 200809L /* mkdir */
#include <facemuscle/facemuscle.h>

#include <errno.h>
#include <sys/stat.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FPS 30.0

/* A query's record: zeroed, its struct_size set. */
#define QUERY_INIT(record)                                                                         \
    do {                                                                                           \
        memset(&(record), 0, sizeof(record));                                                      \
        (record).struct_size = sizeof(record);                                                     \
    } while (0)

static void fail(const char *what, const fm_error *err)
{
    fprintf(stderr, "gltf_write_cases: %s: %s\n", what, err ? err->message : "failed");
    exit(1);
}

#define CHECK(call, what, err)                                                                     \
    do {                                                                                           \
        if ((call) != FM_OK)                                                                       \
            fail(what, err);                                                                       \
    } while (0)

/* The output: reference.bin grows one frame at a time; reference.json is written as we go. */
typedef struct out_files {
    FILE *json;
    FILE *bin;
    uint64_t floats; /* written to bin so far */
    uint32_t vertex_count;
    float *frame;
    float *normals;
    int first; /* no comma before the next item of the current list */
} out_files;

static void json(out_files *o, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vfprintf(o->json, fmt, ap);
    va_end(ap);
}

static void item(out_files *o)
{
    json(o, o->first ? "\n    " : ",\n    ");
    o->first = 0;
}

static void append_floats(out_files *o, const float *xyz)
{
    if (fwrite(xyz, sizeof(float) * 3, o->vertex_count, o->bin) != o->vertex_count)
        fail("writing reference.bin", NULL);
    o->floats += 3u * (uint64_t)o->vertex_count;
}

/* Evaluates the face and appends its positions to reference.bin, and with `normals` its unit
 * normals (fm_face_evaluate_normals) right after them; returns the positions' offset. */
static uint64_t append_frame(out_files *o, const fm_face *face, int normals)
{
    uint64_t at = o->floats;
    if (normals) {
        if (fm_face_evaluate_normals(face, o->frame, 12, o->normals, 12) != FM_OK)
            fail("fm_face_evaluate_normals", NULL);
    } else if (fm_face_evaluate(face, o->frame, 12) != FM_OK) {
        fail("fm_face_evaluate", NULL);
    }
    append_floats(o, o->frame);
    if (normals)
        append_floats(o, o->normals);
    return at;
}

static int32_t write_to_file(void *user, const void *data, size_t size)
{
    return fwrite(data, 1, size, (FILE *)user) == size ? 0 : 1;
}

/* The expressions the sweep keys: the jaw alone, the lids alone, displacement muscles only. */
static const char *const JAW_UNITS[] = {"AU26"};
static const char *const LID_UNITS[] = {"AU45"};
static const char *const CHEEK_UNITS[] = {"AU12", "AU6"};
static const float ONE[] = {1.0f, 1.0f};

/* The sweep: each unit goes 0 -> 1 -> 0 over two seconds, one after another, so each sample
 * shows one unit at one value: jaw [0, 2], lids [2, 4], cheeks (displacement only) [4, 6]. */
static void build_sweep(fm_track *track)
{
    static const char *const names[] = {"test_jaw", "test_lids", "test_cheeks"};
    fm_error err;
    for (int i = 0; i < 3; i++) {
        double t0 = 2.0 * i;
        CHECK(fm_track_add_expression_key(track, t0, names[i], 0.0f, &err), "sweep key", &err);
        CHECK(fm_track_add_expression_key(track, t0 + 1.0, names[i], 1.0f, &err), "sweep key",
              &err);
        CHECK(fm_track_add_expression_key(track, t0 + 2.0, names[i], 0.0f, &err), "sweep key",
              &err);
    }
}

static const char *sweep_segment(double t) { return t < 2.0 ? "jaw" : t < 4.0 ? "lids" : "cheeks"; }

/* Speech with an expression under it: "hello" (HH AH L OW), a pause and "ma", over a smile. */
static void build_speech(fm_track *track)
{
    static const char *const phonemes[] = {"HH", "AH", "L", "OW", "sil", "M", "AA"};
    static const double ends[] = {0.30, 0.42, 0.55, 0.80, 1.00, 1.12, 1.40};
    fm_error err;
    double start = 0.2;
    for (int i = 0; i < 7; i++) {
        uint32_t id = 0;
        while (id < FM_PHONEME_COUNT && strcmp(fm_phoneme_name(id), phonemes[i]) != 0)
            id++;
        CHECK(fm_track_add_phoneme(track, start, ends[i], id, 1.0f, &err), "phoneme", &err);
        start = ends[i];
    }
    CHECK(fm_track_add_expression_key(track, 0.0, "smile", 0.0f, &err), "smile key", &err);
    CHECK(fm_track_add_expression_key(track, 1.0, "smile", 0.8f, &err), "smile key", &err);
    CHECK(fm_track_add_expression_key(track, 1.6, "smile", 0.3f, &err), "smile key", &err);
}

/* One file to write. */
typedef struct gltf_case {
    const char *file;
    uint32_t targets;
    int32_t form;
    uint32_t flags;
    int animation; /* 0 none, 1 sweep, 2 speech */
    int embedded;  /* 1: fm_gltf_write into a .gltf (buffer as a data: URI) */
} gltf_case;

static const gltf_case CASES[] = {
    {"au_morphs.glb", FM_GLTF_TARGETS_ACTION_UNITS, FM_GLTF_FORM_MORPHS, 0, 1, 0},
    {"au_joints.glb", FM_GLTF_TARGETS_ACTION_UNITS, FM_GLTF_FORM_JOINTS, 0, 1, 0},
    {"au_morphs.gltf", FM_GLTF_TARGETS_ACTION_UNITS, FM_GLTF_FORM_MORPHS, 0, 0, 0},
    {"au_joints_embedded.gltf", FM_GLTF_TARGETS_ACTION_UNITS, FM_GLTF_FORM_JOINTS, 0, 1, 1},
    {"muscles_morphs.glb", FM_GLTF_TARGETS_MUSCLES, FM_GLTF_FORM_MORPHS, 0, 0, 0},
    {"muscles_joints.glb", FM_GLTF_TARGETS_MUSCLES, FM_GLTF_FORM_JOINTS, 0, 1, 0},
    {"all_morphs.glb",
     FM_GLTF_TARGETS_ACTION_UNITS | FM_GLTF_TARGETS_VISEMES | FM_GLTF_TARGETS_EXPRESSIONS |
         FM_GLTF_TARGETS_ARKIT,
     FM_GLTF_FORM_MORPHS, 0, 2, 0},
    {"arkit_joints_no_normals.glb", FM_GLTF_TARGETS_ARKIT, FM_GLTF_FORM_JOINTS, FM_GLTF_NO_NORMALS,
     2, 0},
    {"speech_joints.glb", FM_GLTF_TARGETS_ACTION_UNITS, FM_GLTF_FORM_JOINTS, 0, 2, 0},
    {"face.glb", FM_GLTF_TARGETS_ACTION_UNITS, FM_GLTF_FORM_MORPHS, 0, 2, 0},
};

static void target_list(out_files *o, uint32_t targets)
{
    static const char *const names[] = {"action_units", "visemes", "expressions", "arkit",
                                        "muscles"};
    int first = 1;
    json(o, "[");
    for (int i = 0; i < 5; i++) {
        if (targets & (1u << i)) {
            json(o, "%s\"%s\"", first ? "" : ", ", names[i]);
            first = 0;
        }
    }
    json(o, "]");
}

static void write_case(const char *dir, const gltf_case *c, const fm_rig *rig,
                       const fm_expressions *expressions, const fm_phonemes *phonemes,
                       const fm_track *sweep, const fm_track *speech, out_files *o)
{
    char path[4096];
    fm_error err;
    fm_gltf_desc desc;
    fm_gltf_desc_default(&desc);
    desc.targets = c->targets;
    desc.form = c->form;
    desc.flags = c->flags;
    desc.expressions = expressions;
    desc.phonemes = phonemes;
    desc.track = c->animation == 1 ? sweep : c->animation == 2 ? speech : NULL;
    desc.fps = FPS;
    snprintf(path, sizeof path, "%s/%s", dir, c->file);
    if (c->embedded) {
        FILE *f = fopen(path, "wb");
        if (!f)
            fail(path, NULL);
        CHECK(fm_gltf_write(rig, &desc, write_to_file, f, &err), c->file, &err);
        if (fclose(f) != 0)
            fail(path, NULL);
    } else {
        CHECK(fm_gltf_save(rig, &desc, path, &err), c->file, &err);
    }
    item(o);
    json(o, "{\"file\": \"%s\", \"targets\": ", c->file);
    target_list(o, c->targets);
    json(o, ", \"form\": \"%s\", \"normals\": %s, \"animation\": %s}",
         c->form == FM_GLTF_FORM_JOINTS ? "joints" : "morphs",
         (c->flags & FM_GLTF_NO_NORMALS) ? "false" : "true",
         c->animation == 1   ? "\"sweep\""
         : c->animation == 2 ? "\"speech\""
                             : "null");
}

/* Whether any muscle of action unit `au` rotates. */
static int rotates(const fm_rig *rig, const fm_muscles *muscles, uint32_t au)
{
    fm_action_unit_desc d;
    fm_action_unit_desc_default(&d);
    if (fm_rig_get_action_unit(rig, au, &d) != FM_OK)
        fail("fm_rig_get_action_unit", NULL);
    for (uint32_t i = 0; i < d.channel_count; i++) {
        uint32_t m;
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
        if (fm_muscles_find(muscles, d.muscles[i], &m) != FM_OK ||
            fm_muscles_get_muscle(muscles, m, &md, NULL) != FM_OK)
            fail("fm_muscles_get_muscle", NULL);
        if (md.kind == FM_MUSCLE_ROTATION)
            return 1;
    }
    return 0;
}

/* Poses: one input set on an otherwise rest face, its frame and the weights that a file's
 * targets of kind `set` take for it. */
static void pose_begin(out_files *o, const char *set, const char *name, const char *kind)
{
    item(o);
    json(o, "{\"set\": \"%s\", \"name\": \"%s\", \"kind\": \"%s\", \"weights\": {", set, name,
         kind);
}

/* Ends the pose with the face's frame; returns its offset. */
static uint64_t pose_end(out_files *o, const fm_face *face)
{
    uint64_t at = append_frame(o, face, 1);
    json(o, "}, \"offset\": %llu}", (unsigned long long)at);
    return at;
}

static void write_poses(out_files *o, fm_face *face, const fm_rig *rig, const fm_muscles *muscles,
                        const fm_expressions *expressions, const fm_phonemes *phonemes)
{
    static const float values[] = {0.25f, 0.5f, 1.0f};
    fm_error err;
    fm_rig_info ri;
    QUERY_INIT(ri);
    fm_rig_get_info(rig, &ri);
    float *acts = malloc(sizeof(float) * ri.muscle_count);
    float *aus = calloc(ri.action_unit_count, sizeof(float));
    if (!acts || !aus)
        fail("out of memory", NULL);

    /* Each action unit alone, at three values: its own target (AU targets), and the
     * displacement muscles' activations it gives (muscle targets). */
    for (uint32_t a = 0; a < ri.action_unit_count; a++) {
        fm_action_unit_desc d;
        fm_action_unit_desc_default(&d);
        fm_rig_get_action_unit(rig, a, &d);
        const char *kind = rotates(rig, muscles, a) ? "rotation" : "displacement";
        for (int v = 0; v < 3; v++) {
            char name[128];
            snprintf(name, sizeof name, "%s@%g", d.name, values[v]);
            fm_face_reset(face);
            CHECK(fm_face_set_action_unit(face, d.name, values[v], &err), d.name, &err);
            pose_begin(o, "action_units", name, kind);
            json(o, "\"%s\": %.9g", d.name, values[v]);
            uint64_t at = pose_end(o, face);

            /* Muscle targets have no rotations: a rotating unit is only in the animation. */
            if (strcmp(kind, "rotation") == 0)
                continue;
            CHECK(fm_face_get_activations(face, acts, ri.muscle_count), "activations", NULL);
            pose_begin(o, "muscles", name, kind);
            int first = 1;
            for (uint32_t m = 0; m < ri.muscle_count; m++) {
                fm_muscle_desc md;
                fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
                fm_muscles_get_muscle(muscles, m, &md, NULL);
                if (acts[m] != 0.0f && md.kind != FM_MUSCLE_ROTATION) {
                    json(o, "%s\"%s\": %.9g", first ? "" : ", ", md.name, acts[m]);
                    first = 0;
                }
            }
            json(o, "}, \"offset\": %llu}", (unsigned long long)at); /* the same frame */
        }
    }

    /* A mixed pose: several units at once (additive targets add). */
    {
        static const char *const names[] = {"AU1", "AU12L", "AU4", "AU20R", "AU10"};
        static const float mixed[] = {0.6f, 0.9f, 0.3f, 0.7f, 0.4f};
        fm_face_reset(face);
        pose_begin(o, "action_units", "mixed", "displacement");
        for (int i = 0; i < 5; i++) {
            CHECK(fm_face_set_action_unit(face, names[i], mixed[i], &err), names[i], &err);
            json(o, "%s\"%s\": %.9g", i ? ", " : "", names[i], mixed[i]);
        }
        pose_end(o, face);
    }

    /* Each expression at 0.7 (its target, and its units' targets in an AU file). */
    fm_expressions_info ei;
    QUERY_INIT(ei);
    fm_expressions_get_info(expressions, &ei);
    for (uint32_t e = 0; e < ei.expression_count; e++) {
        fm_expression_desc d;
        fm_expression_desc_default(&d);
        fm_expressions_get(expressions, e, &d);
        if (strncmp(d.name, "test_", 5) == 0)
            continue;
        int rot = 0;
        for (uint32_t i = 0; i < d.count; i++) {
            uint32_t a;
            fm_rig_find_action_unit(rig, d.action_units[i], &a);
            rot |= rotates(rig, muscles, a);
        }
        fm_face_reset(face);
        CHECK(fm_face_set_expression(face, d.name, 0.7f, &err), d.name, &err);
        pose_begin(o, "expressions", d.name, rot ? "rotation" : "displacement");
        json(o, "\"%s\": 0.7", d.name);
        pose_end(o, face);
    }

    /* Each viseme at 0.8, set on the face as its action unit values. */
    for (uint32_t v = 0; v < FM_VISEME_COUNT; v++) {
        fm_viseme_desc d;
        fm_viseme_desc_default(&d);
        CHECK(fm_phonemes_get_viseme(phonemes, v, &d), "viseme", NULL);
        memset(aus, 0, sizeof(float) * ri.action_unit_count);
        int rot = 0;
        for (uint32_t i = 0; i < d.count; i++) {
            uint32_t a;
            fm_rig_find_action_unit(rig, d.action_units[i], &a);
            aus[a] += 0.8f * d.values[i];
            rot |= rotates(rig, muscles, a);
        }
        fm_face_reset(face);
        CHECK(fm_face_set_action_units(face, aus, ri.action_unit_count, &err), d.name, &err);
        pose_begin(o, "visemes", fm_viseme_name(v), rot ? "rotation" : "displacement");
        json(o, "\"%s\": 0.8", fm_viseme_name(v));
        pose_end(o, face);
    }

    /* Each ARKit shape at 0.6, and a mixed capture frame. */
    float arkit[FM_ARKIT_SHAPE_COUNT];
    for (uint32_t s = 0; s <= FM_ARKIT_SHAPE_COUNT; s++) {
        fm_arkit_shape shape;
        QUERY_INIT(shape);
        int rot = 0;
        memset(arkit, 0, sizeof arkit);
        if (s < FM_ARKIT_SHAPE_COUNT) {
            CHECK(fm_arkit_get_shape(s, &shape), "fm_arkit_get_shape", NULL);
            arkit[s] = 0.6f;
        } else {
            shape.name = "capture_frame";
            for (uint32_t i = 0; i < FM_ARKIT_SHAPE_COUNT; i++)
                arkit[i] = (float)((i * 37u) % 11u) / 20.0f;
        }
        for (uint32_t k = 0; k < FM_ARKIT_SHAPE_COUNT; k++) {
            fm_arkit_shape sk;
            QUERY_INIT(sk);
            fm_arkit_get_shape(k, &sk);
            for (uint32_t i = 0; arkit[k] != 0.0f && i < sk.term_count; i++) {
                uint32_t a;
                if (fm_rig_find_action_unit(rig, sk.terms[i].action_unit, &a) == FM_OK)
                    rot |= rotates(rig, muscles, a);
            }
        }
        fm_face_reset(face);
        CHECK(fm_face_set_arkit(face, arkit, FM_ARKIT_SHAPE_COUNT, &err), "arkit", &err);
        pose_begin(o, "arkit", shape.name, rot ? "rotation" : "displacement");
        int first = 1;
        for (uint32_t k = 0; k < FM_ARKIT_SHAPE_COUNT; k++) {
            fm_arkit_shape sk;
            QUERY_INIT(sk);
            fm_arkit_get_shape(k, &sk);
            if (arkit[k] != 0.0f) {
                json(o, "%s\"%s\": %.9g", first ? "" : ", ", sk.name, arkit[k]);
                first = 0;
            }
        }
        pose_end(o, face);
    }
    free(acts);
    free(aus);
}

/* The library's frames at the animation's sample times, and half-way between them. */
static void write_samples(out_files *o, fm_face *face, const fm_track *track, const char *name)
{
    fm_error err;
    fm_track_info ti;
    QUERY_INIT(ti);
    fm_track_get_info(track, &ti);
    uint32_t frames = (uint32_t)ceil(ti.end_time * FPS - 1e-9) + 1;
    json(o, "%s\n  \"%s\": {\"fps\": %g, \"end_time\": %.9g, \"samples\": [", o->first ? "" : ",",
         name, FPS, ti.end_time);
    o->first = 1;
    for (uint32_t k = 0; k < 2 * frames - 1; k++) {
        double t = k * 0.5 / FPS;
        fm_face_reset(face);
        CHECK(fm_face_set_track(face, track, t, &err), "fm_face_set_track", &err);
        item(o);
        json(o, "{\"time\": %.17g, \"on_frame\": %s, \"segment\": \"%s\", \"offset\": %llu}", t,
             k % 2 ? "false" : "true", strcmp(name, "sweep") == 0 ? sweep_segment(t) : "speech",
             (unsigned long long)append_frame(o, face, 0));
    }
    json(o, "]}");
    o->first = 0;
}

/* The mesh's box and landmarks at rest: how the browser test frames the face, and where it
 * looks for the mouth. */
static void write_landmarks(out_files *o, const fm_mesh *mesh)
{
    fm_mesh_info mi;
    QUERY_INIT(mi);
    fm_mesh_get_info(mesh, &mi);
    float *rest = malloc(sizeof(float) * 3 * mi.vertex_count);
    if (!rest || fm_mesh_get_positions(mesh, rest, 12) != FM_OK)
        fail("fm_mesh_get_positions", NULL);
    json(o, "  \"bounds\": [[%.9g, %.9g, %.9g], [%.9g, %.9g, %.9g]],\n", mi.bounds_min[0],
         mi.bounds_min[1], mi.bounds_min[2], mi.bounds_max[0], mi.bounds_max[1], mi.bounds_max[2]);
    json(o, "  \"landmarks\": {");
    for (uint32_t i = 0; i < mi.landmark_count; i++) {
        fm_landmark_desc l;
        if (fm_mesh_get_landmark(mesh, i, &l) != FM_OK)
            fail("fm_mesh_get_landmark", NULL);
        const float *p = rest + 3 * (size_t)l.vertex;
        json(o, "%s\n    \"%s\": {\"vertex\": %u, \"position\": [%.9g, %.9g, %.9g]}", i ? "," : "",
             l.name, l.vertex, p[0], p[1], p[2]);
    }
    json(o, "\n  },\n");
    free(rest);
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 3 || (argc == 3 && strcmp(argv[2], "--reference-only") != 0)) {
        fprintf(stderr, "usage: gltf_write_cases OUT_DIR [--reference-only]\n");
        return 2;
    }
    int reference_only = argc == 3;
    const char *dir = argv[1];
    fm_error err;
    fm_rig *rig = NULL;
    /* Detail 1: the whole head at its smallest, so that the readback in pure Python stays
     * quick; every part and muscle of the other details is there. */
    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    rd.detail = 1;
    CHECK(fm_rig_create_default(&rd, &rig, &err), "fm_rig_create_default", &err);
    fm_rig_info ri;
    QUERY_INIT(ri);
    fm_rig_get_info(rig, &ri);
    fm_rig_report report;
    QUERY_INIT(report);
    fm_rig_get_report(rig, &report);

    fm_expression_desc extra[3];
    const char *const *units[3] = {JAW_UNITS, LID_UNITS, CHEEK_UNITS};
    static const char *const extra_names[3] = {"test_jaw", "test_lids", "test_cheeks"};
    for (int i = 0; i < 3; i++) {
        fm_expression_desc_default(&extra[i]);
        extra[i].name = extra_names[i];
        extra[i].count = i == 2 ? 2 : 1;
        extra[i].action_units = units[i];
        extra[i].values = ONE;
    }
    fm_expressions_desc ed;
    fm_expressions_desc_default(&ed);
    ed.expressions = extra;
    ed.expression_count = 3;
    fm_expressions *expressions = NULL;
    CHECK(fm_expressions_create(rig, &ed, &expressions, &err), "fm_expressions_create", &err);
    fm_phonemes *phonemes = NULL;
    CHECK(fm_phonemes_create(rig, NULL, &phonemes, &err), "fm_phonemes_create", &err);
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = expressions;
    fm_track *sweep = NULL, *speech = NULL;
    CHECK(fm_track_create(phonemes, &td, &sweep, &err), "fm_track_create", &err);
    CHECK(fm_track_create(phonemes, &td, &speech, &err), "fm_track_create", &err);
    build_sweep(sweep);
    build_speech(speech);

    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = rig;
    fd.expressions = expressions;
    fm_face *face = NULL;
    CHECK(fm_face_create(&fd, &face, &err), "fm_face_create", &err);

    if (mkdir(dir, 0777) != 0 && errno != EEXIST)
        fail(dir, NULL);
    char path[4096];
    out_files o = {0};
    o.vertex_count = ri.vertex_count;
    o.frame = malloc(sizeof(float) * 3 * ri.vertex_count);
    o.normals = malloc(sizeof(float) * 3 * ri.vertex_count);
    snprintf(path, sizeof path, "%s/reference.json", dir);
    o.json = fopen(path, "w");
    snprintf(path, sizeof path, "%s/reference.bin", dir);
    o.bin = fopen(path, "wb");
    if (!o.frame || !o.normals || !o.json || !o.bin)
        fail("cannot create reference.json or reference.bin in the output folder", NULL);

    json(&o, "{\n  \"library\": \"%s\",\n  \"eye_distance\": %.9g,\n  \"vertex_count\": %u,\n",
         fm_version_string(), report.scale, ri.vertex_count);
    json(&o,
         "  \"frame\": {\"origin\": [%.9g, %.9g, %.9g], \"up\": [%.9g, %.9g, %.9g], "
         "\"forward\": [%.9g, %.9g, %.9g]},\n",
         report.origin[0], report.origin[1], report.origin[2], report.up[0], report.up[1],
         report.up[2], report.forward[0], report.forward[1], report.forward[2]);
    write_landmarks(&o, ri.mesh);
    json(&o, "  \"files\": [");
    o.first = 1;
    for (size_t i = 0; i < sizeof CASES / sizeof CASES[0]; i++)
        if (!reference_only)
            write_case(dir, &CASES[i], rig, expressions, phonemes, sweep, speech, &o);
    json(&o, "\n  ],\n  \"rest_offset\": %llu,\n  \"poses\": [",
         (unsigned long long)append_frame(&o, face, 1));
    o.first = 1;
    write_poses(&o, face, rig, ri.muscles, expressions, phonemes);
    json(&o, "\n  ],\n  \"animations\": {");
    o.first = 1;
    write_samples(&o, face, sweep, "sweep");
    write_samples(&o, face, speech, "speech");
    json(&o, "\n  }\n}\n");
    if (fclose(o.json) != 0 || fclose(o.bin) != 0)
        fail("writing the reference files", NULL);
    printf("gltf_write_cases: %zu files and reference frames (%llu floats) in %s\n",
           sizeof CASES / sizeof CASES[0], (unsigned long long)o.floats, dir);

    free(o.frame);
    free(o.normals);
    fm_face_destroy(face);
    fm_track_destroy(sweep);
    fm_track_destroy(speech);
    fm_phonemes_destroy(phonemes);
    fm_expressions_destroy(expressions);
    fm_rig_destroy(rig);
    return 0;
}
