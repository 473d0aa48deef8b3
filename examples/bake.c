/* fm-bake: a rig baked into a glTF 2.0 file that engines read (three.js, Blender, Unity, Unreal,
 * Godot): the mesh, morph targets of the chosen sets and, from a track file, an animation.
 *
 * usage: fm-bake [options] OUT.glb | OUT.gltf
 *   --rig FILE         a rig file (docs/formats.md); default: the built-in face's default rig
 *   --detail N         the built-in face's detail, 1..3 (default 2)
 *   --targets LIST     comma-separated sets: au, visemes, expressions, arkit, muscles
 *                      (default: au)
 *   --form F           morphs (default: every muscle as morph targets) or joints (the jaw and
 *                      lids as joints of a skin, the other muscles as morph targets)
 *   --track FILE       an animation from a track file, sampled as a face plays it
 *   --track-format F   tsv (default), rhubarb-tsv, rhubarb-json or live-link
 *   --say TEXT         an animation of the face speaking TEXT, through espeak-ng as fm-say
 *                      speaks it (when built with espeak-ng); --wav FILE keeps its audio, to
 *                      play beside the animation, --voice V chooses the voice
 *   --fps N            samples per second of the animation, 1..1000 (default 30)
 *   --no-normals       no normals and no normal deltas
 *   --name NAME        the mesh's and node's name (default "face")
 * A path ending in .glb gives one GLB file; any other gives OUT.gltf and OUT.bin beside it.
 * Exit status: 0 on success, 1 on a failure, 2 on bad usage. */
#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef FM_BAKE_SPEAK
#include "speak.h"
#endif

static int usage(const char *why)
{
    fprintf(stderr,
            "fm-bake: %s\n"
            "usage: fm-bake [--rig FILE] [--detail N] [--targets au,visemes,expressions,"
            "arkit,muscles]\n"
            "               [--form morphs|joints] [--track FILE [--track-format F]]\n"
            "               [--say TEXT [--voice V] [--wav FILE]] "
            "[--fps N]\n"
            "               [--no-normals] [--name NAME] OUT.glb|OUT.gltf\n",
            why);
    return 2;
}

/* The set flags of a comma-separated list, or 0 for an unknown name. */
static uint32_t parse_targets(const char *list)
{
    static const struct {
        const char *name;
        uint32_t flag;
    } sets[] = {{"au", FM_GLTF_TARGETS_ACTION_UNITS},
                {"visemes", FM_GLTF_TARGETS_VISEMES},
                {"expressions", FM_GLTF_TARGETS_EXPRESSIONS},
                {"arkit", FM_GLTF_TARGETS_ARKIT},
                {"muscles", FM_GLTF_TARGETS_MUSCLES}};
    uint32_t flags = 0;
    const char *p = list;
    while (*p) {
        size_t n = strcspn(p, ",");
        uint32_t found = 0;
        for (size_t i = 0; i < sizeof sets / sizeof sets[0]; i++)
            if (strlen(sets[i].name) == n && strncmp(sets[i].name, p, n) == 0)
                found = sets[i].flag;
        if (!found)
            return 0;
        flags |= found;
        p += n;
        if (*p == ',')
            p++;
    }
    return flags;
}

static int32_t parse_track_format(const char *s)
{
    if (strcmp(s, "tsv") == 0)
        return FM_TRACK_FORMAT_TSV;
    if (strcmp(s, "rhubarb-tsv") == 0)
        return FM_TRACK_FORMAT_RHUBARB_TSV;
    if (strcmp(s, "rhubarb-json") == 0)
        return FM_TRACK_FORMAT_RHUBARB_JSON;
    if (strcmp(s, "live-link") == 0)
        return FM_TRACK_FORMAT_LIVE_LINK_CSV;
    return FM_TRACK_FORMAT_NONE;
}

#ifdef FM_BAKE_SPEAK
/* The track of the face speaking `text`: espeak-ng's phoneme events, as fm-say builds them,
 * and its audio in wav_path when given. 0, or 1 after a message. */
static int speak_track(const char *text, const char *voice, const char *wav_path,
                       const fm_expressions *expressions, const fm_phonemes *phonemes,
                       fm_track **out)
{
    speech s;
    segments sg;
    memset(&s, 0, sizeof s);
    memset(&sg, 0, sizeof sg);
    fm_error err;
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = expressions;
    int status = speak_synthesize("fm-bake", voice, 0, text, &s);
    if (status == 0 && fm_track_create(phonemes, &td, out, &err) != FM_OK) {
        fprintf(stderr, "fm-bake: %s\n", err.message);
        status = 1;
    }
    double duration = s.rate > 0 ? fmax((double)s.sample_count / s.rate, s.end_time) : 0.0;
    if (status == 0)
        status = speak_build_track("fm-bake", &s, duration, *out, &sg) != 0;
    if (status == 0 && wav_path)
        status = speak_write_wav("fm-bake", wav_path, &s) != 0;
    free(sg.items);
    speech_free(&s);
    return status ? 1 : 0;
}
#endif

int main(int argc, char **argv)
{
    const char *rig_path = NULL, *track_path = NULL, *out = NULL, *name = NULL;
    const char *text = NULL, *voice = "en", *wav_path = NULL;
    int detail = 2, track_format = FM_TRACK_FORMAT_TSV, normals = 1;
    uint32_t targets = FM_GLTF_TARGETS_ACTION_UNITS;
    int32_t form = FM_GLTF_FORM_MORPHS;
    double fps = 30.0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--no-normals") == 0) {
            normals = 0;
            continue;
        }
        if (a[0] != '-') {
            if (out)
                return usage("give one output file");
            out = a;
            continue;
        }
        if (!v)
            return usage("an option needs a value");
        i++;
        if (strcmp(a, "--rig") == 0) {
            rig_path = v;
        } else if (strcmp(a, "--detail") == 0) {
            detail = atoi(v);
            if (detail < 1 || detail > 3)
                return usage("--detail takes 1, 2 or 3");
        } else if (strcmp(a, "--targets") == 0) {
            targets = parse_targets(v);
            if (!targets)
                return usage("--targets takes au, visemes, expressions, arkit, muscles");
        } else if (strcmp(a, "--form") == 0) {
            if (strcmp(v, "morphs") == 0)
                form = FM_GLTF_FORM_MORPHS;
            else if (strcmp(v, "joints") == 0)
                form = FM_GLTF_FORM_JOINTS;
            else
                return usage("--form takes morphs or joints");
        } else if (strcmp(a, "--track") == 0) {
            track_path = v;
        } else if (strcmp(a, "--say") == 0) {
            text = v;
        } else if (strcmp(a, "--voice") == 0) {
            voice = v;
        } else if (strcmp(a, "--wav") == 0) {
            wav_path = v;
        } else if (strcmp(a, "--track-format") == 0) {
            track_format = parse_track_format(v);
            if (track_format == FM_TRACK_FORMAT_NONE)
                return usage("--track-format takes tsv, rhubarb-tsv, rhubarb-json, live-link");
        } else if (strcmp(a, "--fps") == 0) {
            fps = atof(v);
            if (!(fps >= 1.0 && fps <= 1000.0))
                return usage("--fps takes a number from 1 to 1000");
        } else if (strcmp(a, "--name") == 0) {
            name = v;
        } else {
            return usage("unknown option");
        }
    }
    if (!out)
        return usage("give the output file");
    if (text && track_path)
        return usage("give --track or --say, not both");
    if (wav_path && !text)
        return usage("--wav needs --say");
#ifndef FM_BAKE_SPEAK
    if (text) {
        fprintf(stderr, "fm-bake: --say needs espeak-ng, and this fm-bake was built without it "
                        "(apt-get install libespeak-ng-dev, then build again)\n");
        return 1;
    }
#endif

    fm_error err;
    fm_rig *rig = NULL;
    fm_expressions *expressions = NULL;
    fm_phonemes *phonemes = NULL;
    fm_track *track = NULL;
    int status = 1;
    if (rig_path) {
        if (fm_rig_load(rig_path, NULL, &rig, &expressions, &phonemes, &err) != FM_OK)
            goto fail;
    } else {
        fm_default_rig_desc rd;
        fm_default_rig_desc_default(&rd);
        rd.detail = (uint32_t)detail;
        if (fm_rig_create_default(&rd, &rig, &err) != FM_OK ||
            fm_expressions_create(rig, NULL, &expressions, &err) != FM_OK ||
            fm_phonemes_create(rig, NULL, &phonemes, &err) != FM_OK)
            goto fail;
    }
    if (track_path) {
        fm_track_desc td;
        fm_track_desc_default(&td);
        td.expressions = expressions;
        if (fm_track_create(phonemes, &td, &track, &err) != FM_OK ||
            fm_track_load(track, track_path, track_format, &err) != FM_OK)
            goto fail;
    }
#ifdef FM_BAKE_SPEAK
    if (text && speak_track(text, voice, wav_path, expressions, phonemes, &track) != 0)
        goto done;
#endif
    fm_gltf_desc gd;
    fm_gltf_desc_default(&gd);
    gd.targets = targets;
    gd.form = form;
    gd.flags = normals ? 0u : FM_GLTF_NO_NORMALS;
    gd.expressions = expressions;
    gd.phonemes = phonemes;
    gd.track = track;
    gd.fps = fps;
    gd.name = name;
    if (fm_gltf_save(rig, &gd, out, &err) != FM_OK)
        goto fail;
    status = 0;
    goto done;
fail:
    fprintf(stderr, "fm-bake: %s\n", err.message);
done:
    fm_track_destroy(track);
    fm_phonemes_destroy(phonemes);
    fm_expressions_destroy(expressions);
    fm_rig_destroy(rig);
    return status;
}
