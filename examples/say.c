/* fm-say: text in, talking face out.
 *
 * Speaks the text with espeak-ng's library (speak.c, shared with `facemuscle say`), keeping its
 * audio and its phoneme events; writes the audio as speech.wav and the phonemes, mapped to the
 * library's ARPAbet set, as a timed phoneme track (phonemes.tsv, the library's TSV track
 * format, read back with fm_track_load to check it). Then drives the ready face (the built-in
 * face with its rig, expressions and visemes, made in one call) with that track, optionally
 * holding an expression while it talks, and draws one PNG per video frame (front and
 * three-quarter views, shaded by render.c as fm-demo draws them, or wire frames by face_view.c
 * with --wire). When ffmpeg is on
 * PATH, it joins the frames and the audio into say.mp4. Prints what it wrote and where the
 * time went.
 *
 * usage: fm-say [options] "text to speak" [output-folder]
 *   --voice NAME           espeak-ng voice (default: en-us)
 *   --rate WPM             speaking rate in words per minute, 80..450 (default: the voice's)
 *   --fps N                video frames per second, 1..120 (default: 30)
 *   --size WxH             frame size in pixels, each 64..4096 (default: 640x360)
 *   --expression N[=W]     an expression held while talking, weight 0..1 (default: none)
 *   --detail N             detail of the built-in face, 1..3 (default: 2)
 *   --mesh FILE            your own face mesh (OBJ) instead, with --landmarks FILE|mediapipe
 *   --no-video             write the frames but do not run ffmpeg
 *   --wire                 wire frames instead of shaded pictures
 *   --no-idle              no idle motion (blinks, glances, breath) while it talks
 * The output folder defaults to fm-say. Exit status: 0 on success, 1 on a failure, 2 on bad
 * usage. */
#define _POSIX_C_SOURCE 200809L

#include <facemuscle/facemuscle.h>

#include <espeak-ng/speak_lib.h> /* the rate limits */

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "canvas.h"
#include "cli.h"
#include "face_view.h"
#include "image_write.h"
#include "own_mesh.h"
#include "render.h"
#include "speak.h"

#define REST_SECONDS 0.2 /* frames after the audio ends, so the face comes to rest */
#define PATH_SIZE SPEAK_PATH_SIZE

typedef struct options {
    const char *text;
    const char *folder;
    const char *voice;
    int rate; /* 0: the voice's own */
    int fps;
    int width, height;
    char expression[128]; /* "" for none */
    float expression_weight;
    uint32_t detail;
    const char *mesh, *landmarks; /* your own mesh, or NULL */
    int video;
    int wire, idle;
} options;

static const char HELP[] =
    "usage: fm-say [options] \"text to speak\" [output-folder]\n"
    "Speaks the text with espeak-ng and animates the built-in face to it: writes speech.wav,\n"
    "phonemes.tsv (the timed phonemes), frame-00001.png ... (front and three-quarter views,\n"
    "shaded) and, when ffmpeg is on PATH, say.mp4 with the audio, into the output folder\n"
    "(default: fm-say).\n"
    "  --voice NAME          espeak-ng voice (default: en-us)\n"
    "  --rate WPM            speaking rate in words per minute, 80..450 (default: the voice's)\n"
    "  --fps N               video frames per second, 1..120 (default: 30)\n"
    "  --size WxH            frame size in pixels, each 64..4096 (default: 640x360)\n"
    "  --expression N[=W]    an expression held while talking, e.g. smile=0.6; the weight is\n"
    "                        0..1 (default 1); default: none\n"
    "  --detail N            detail of the built-in face, 1..3 (default: 2)\n"
    "  --mesh FILE           your own face mesh (Wavefront OBJ) instead of the built-in face\n"
    "  --landmarks L         its landmarks: a JSON file, or \"mediapipe\" for a MediaPipe mesh\n"
    "  --no-video            do not run ffmpeg (the frames are still written)\n"
    "  --wire                wire frames instead of shaded pictures\n"
    "  --no-idle             no idle motion (blinks, glances, breath; seed 1) while it talks\n"
    "  -h, --help            show this and exit\n"
    "Put -- before a text that starts with '-'.\n";

/* Prints why to stderr with a pointer to --help, and gives the exit status for bad usage. */
static int usage(const char *why, const char *what)
{
    fprintf(stderr, "fm-say: %s%s%s%s\nTry 'fm-say --help'.\n", why, what ? " (got '" : "",
            what ? what : "", what ? "')" : "");
    return 2;
}

/* Returns 0, -1 when help was printed, or 2 after a usage message. */
static int parse_options(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    o->folder = "fm-say";
    o->voice = "en-us";
    o->fps = 30;
    o->width = 640;
    o->height = 360;
    o->detail = 2;
    o->video = 1;
    o->idle = 1;
    int positional = 0, options_done = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (options_done || a[0] != '-' || strcmp(a, "-") == 0) {
            if (positional == 0)
                o->text = a;
            else if (positional == 1)
                o->folder = a;
            else
                return usage("too many arguments: put the text in quotes", a);
            positional++;
            continue;
        }
        if (strcmp(a, "--") == 0) {
            options_done = 1;
            continue;
        }
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(HELP, stdout);
            return -1;
        }
        if (strcmp(a, "--no-video") == 0) {
            o->video = 0;
            continue;
        }
        if (strcmp(a, "--wire") == 0) {
            o->wire = 1;
            continue;
        }
        if (strcmp(a, "--no-idle") == 0) {
            o->idle = 0;
            continue;
        }
        /* The options with a value: "--fps 25" or "--fps=25". */
        char name[32];
        const char *value = NULL, *eq = strchr(a, '=');
        size_t n = eq ? (size_t)(eq - a) : strlen(a);
        if (n >= sizeof name)
            return usage("unknown option", a);
        memcpy(name, a, n);
        name[n] = '\0';
        if (eq) {
            value = eq + 1;
        } else if (i + 1 < argc) {
            value = argv[++i];
        }
        int known = strcmp(name, "--voice") == 0 || strcmp(name, "--rate") == 0 ||
                    strcmp(name, "--fps") == 0 || strcmp(name, "--size") == 0 ||
                    strcmp(name, "--expression") == 0 || strcmp(name, "--detail") == 0 ||
                    strcmp(name, "--mesh") == 0 || strcmp(name, "--landmarks") == 0;
        if (!known)
            return usage("unknown option", a);
        if (!value) {
            fprintf(stderr, "fm-say: %s needs a value\nTry 'fm-say --help'.\n", name);
            return 2;
        }
        if (strcmp(name, "--voice") == 0) {
            if (value[0] == '\0')
                return usage("--voice wants a voice name", value);
            o->voice = value;
        } else if (strcmp(name, "--rate") == 0) {
            if ((o->rate = cli_parse_int(value, espeakRATE_MINIMUM, espeakRATE_MAXIMUM)) < 0)
                return usage("--rate wants words per minute, 80..450", value);
        } else if (strcmp(name, "--fps") == 0) {
            if ((o->fps = cli_parse_int(value, 1, 120)) < 0)
                return usage("--fps wants 1..120", value);
        } else if (strcmp(name, "--mesh") == 0) {
            o->mesh = value;
        } else if (strcmp(name, "--landmarks") == 0) {
            o->landmarks = value;
        } else if (strcmp(name, "--detail") == 0) {
            int d = cli_parse_int(value, 1, 3);
            if (d < 0)
                return usage("--detail wants 1, 2 or 3", value);
            o->detail = (uint32_t)d;
        } else if (strcmp(name, "--size") == 0) {
            if (cli_parse_size(value, 64, 4096, &o->width, &o->height) != 0)
                return usage("--size wants WxH, each 64..4096", value);
        } else { /* --expression NAME[=WEIGHT] */
            const char *w = strchr(value, '=');
            size_t len = w ? (size_t)(w - value) : strlen(value);
            if (len == 0 || len >= sizeof o->expression)
                return usage("--expression wants NAME or NAME=WEIGHT", value);
            memcpy(o->expression, value, len);
            o->expression[len] = '\0';
            o->expression_weight = 1.0f;
            if (w) {
                char *end;
                double weight = strtod(w + 1, &end);
                if (end == w + 1 || *end != '\0' || !(weight >= 0.0 && weight <= 1.0))
                    return usage("--expression wants a weight from 0 to 1 after '='", value);
                o->expression_weight = (float)weight;
            }
        }
    }
    if (!o->text)
        return usage("no text to speak", NULL);
    if (o->text[0] == '\0')
        return usage("the text to speak is empty", NULL);
    if ((o->mesh != NULL) != (o->landmarks != NULL))
        return usage("--mesh and --landmarks go together", o->mesh ? o->mesh : o->landmarks);
    return 0;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------------------------------------------
 * Video: ffmpeg, when it is on PATH. */

/* Encodes the frames and the audio as say.mp4 (cli_encode_mp4; render() removes the frames of
 * an earlier, longer run). Returns 0 and the codec used in *codec, or 1 after a message. */
static int encode_video(const char *ffmpeg, const options *o, const char **codec)
{
    char audio[PATH_SIZE], video[PATH_SIZE];
    int status = -1;
    if (snprintf(audio, sizeof audio, "%s/speech.wav", o->folder) < (int)sizeof audio &&
        snprintf(video, sizeof video, "%s/say.mp4", o->folder) < (int)sizeof video)
        status = cli_encode_mp4("fm-say", ffmpeg, o->folder, o->fps, audio, video, codec);
    if (status < 0)
        fprintf(stderr, "fm-say: the output folder's name is too long for ffmpeg\n");
    return status != 0;
}

/* ---------------------------------------------------------------------------------------------
 * The face. */

typedef struct timings {
    double synthesis, evaluation, drawing, writing, encoding;
} timings;

/* Draws and writes every frame. Returns 0, or 1 after a message. */
static int render(const options *o, fm_face *face, const fm_track *track, int frames, timings *tm)
{
    canvas c;
    face_view view;
    renderer *shaded = NULL;
    render_image image;
    memset(&c, 0, sizeof c);
    memset(&view, 0, sizeof view);
    memset(&image, 0, sizeof image);
    unsigned char palette[768];
    canvas_palette(palette);
    fm_face_info info = {.struct_size = sizeof info};
    fm_rig_info rig = {.struct_size = sizeof rig};
    fm_rig_report report = {.struct_size = sizeof report};
    fm_face_get_info(face, &info);
    fm_rig_get_info(info.rig, &rig);
    fm_rig_get_report(info.rig, &report);
    float *positions = malloc((size_t)info.vertex_count * 3 * sizeof(float));
    float *normals = malloc((size_t)info.vertex_count * 3 * sizeof(float));
    int status = 0, have_axes = report.scale > 0.0f;
    int ready = positions && normals;
    fm_idle *idle = NULL;
    if (ready && o->idle) {
        fm_idle_desc id;
        fm_idle_desc_default(&id);
        id.seed = 1;
        fm_error err;
        if (fm_idle_create(info.rig, &id, &idle, &err) != FM_OK) {
            fprintf(stderr, "fm-say: %s\n", err.message);
            free(positions);
            free(normals);
            return 1;
        }
    }
    if (ready && o->wire)
        ready = face_view_init(&view, rig.mesh, o->width, o->height) == 0 &&
                (!have_axes ||
                 face_view_set_axes(&view, report.left, report.up, report.forward) == 0) &&
                canvas_init(&c, o->width, o->height) == 0;
    else if (ready)
        ready = (shaded = renderer_create(rig.mesh, o->width, o->height)) != NULL &&
                (!have_axes ||
                 renderer_set_axes(shaded, report.left, report.up, report.forward) == 0) &&
                render_image_init(&image, o->width, o->height) == 0;
    if (!ready) {
        fprintf(stderr, "fm-say: cannot allocate a %dx%d frame\n", o->width, o->height);
        status = 1;
    }
    char path[PATH_SIZE], name[32];
    for (int i = 0; i < frames && status == 0; i++) {
        double t0 = now_seconds();
        fm_error err;
        fm_result r = fm_face_set_track(face, track, (double)i / o->fps, &err);
        if (r == FM_OK && idle)
            r = fm_face_set_idle(face, idle, (double)i / o->fps, &err);
        if (r != FM_OK ||
            (r = fm_face_evaluate_normals(face, positions, 12, normals, 12)) != FM_OK) {
            fprintf(stderr, "fm-say: frame %d: %s\n", i + 1,
                    err.message[0] ? err.message : fm_result_string(r));
            status = 1;
            break;
        }
        double t1 = now_seconds();
        if (o->wire)
            face_view_draw(&view, &c, positions);
        else
            renderer_draw(shaded, &image, positions, normals);
        double t2 = now_seconds();
        snprintf(name, sizeof name, "frame-%05d.png", i + 1);
        if (speak_join_path("fm-say", path, o->folder, name) != 0) {
            status = 1;
        } else if ((o->wire ? png_write(path, &c, palette)
                            : png_write_rgb(path, image.width, image.height, image.rgb)) != 0) {
            fprintf(stderr, "fm-say: cannot write %s\n", path);
            status = 1;
        }
        tm->evaluation += t1 - t0;
        tm->drawing += t2 - t1;
        tm->writing += now_seconds() - t2;
    }
    /* Frames of an earlier, longer run would otherwise sit after this run's. */
    for (int i = frames; status == 0; i++) {
        snprintf(name, sizeof name, "frame-%05d.png", i + 1);
        if (speak_join_path("fm-say", path, o->folder, name) != 0 || remove(path) != 0)
            break;
    }
    canvas_free(&c);
    face_view_free(&view);
    renderer_destroy(shaded);
    render_image_free(&image);
    free(positions);
    free(normals);
    fm_face_set_idle(face, NULL, 0.0, NULL); /* the face referenced it */
    fm_idle_destroy(idle);
    return status;
}

int main(int argc, char **argv)
{
    options o;
    int status = parse_options(argc, argv, &o);
    if (status != 0)
        return status < 0 ? 0 : status; /* -1: help was asked for and printed */
    fm_error err;
    fm_face_desc fd;
    fm_face_desc_default(&fd); /* no rig: the ready face, with its expressions and visemes */
    fd.detail = o.detail;
    fm_track_desc td;
    fm_track_desc_default(&td);
    fm_face *face = NULL;
    fm_track *track = NULL;
    fm_rig *own_rig = NULL; /* your own mesh's, with its expressions and visemes */
    fm_expressions *own_expressions = NULL;
    fm_phonemes *own_phonemes = NULL;
    fm_face_info info = {.struct_size = sizeof info};
    speech s;
    segments sg;
    timings tm;
    memset(&s, 0, sizeof s);
    memset(&sg, 0, sizeof sg);
    memset(&tm, 0, sizeof tm);
    char path[PATH_SIZE];
    if (o.mesh) {
        if (own_mesh_rig("fm-say", o.mesh, o.landmarks, &own_rig, &own_expressions,
                         &own_phonemes) != 0)
            return 1;
        fd.rig = own_rig;
        fd.expressions = own_expressions;
    }
    if (fm_face_create(&fd, &face, &err) == FM_OK) {
        fm_face_get_info(face, &info);
        td.expressions = info.expressions; /* keys could hold or blend expressions over speech */
    }
    const fm_phonemes *visemes = own_phonemes ? own_phonemes : info.phonemes;
    if (!face || fm_track_create(visemes, &td, &track, &err) != FM_OK) {
        fprintf(stderr, "fm-say: %s\n", err.message);
        status = 1;
        goto done;
    }
    if (o.expression[0] &&
        fm_face_set_expression(face, o.expression, o.expression_weight, &err) != FM_OK) {
        fprintf(stderr, "fm-say: --expression: %s; the built-in ones are:", err.message);
        for (uint32_t k = 0; k < info.expression_count; k++) {
            fm_expression_desc d;
            fm_expression_desc_default(&d);
            fm_expressions_get(info.expressions, k, &d);
            fprintf(stderr, " %s", d.name);
        }
        fprintf(stderr, "\n");
        status = 2;
        goto done;
    }

    if (mkdir(o.folder, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "fm-say: cannot create %s: %s\n", o.folder, strerror(errno));
        status = 1;
        goto done;
    }
    double t0 = now_seconds();
    if ((status = speak_synthesize("fm-say", o.voice, o.rate, o.text, &s)) != 0)
        goto done;
    tm.synthesis = now_seconds() - t0;
    double duration = fmax((double)s.sample_count / s.rate, s.end_time);
    status = 1;
    if (speak_join_path("fm-say", path, o.folder, "speech.wav") != 0 ||
        speak_write_wav("fm-say", path, &s) != 0)
        goto done;
    printf("wrote %s (%.3f s, %d Hz, 16-bit mono)\n", path, duration, s.rate);

    uint32_t read_back = 0;
    if (speak_build_track("fm-say", &s, duration, track, &sg) != 0 ||
        speak_join_path("fm-say", path, o.folder, "phonemes.tsv") != 0 ||
        speak_write_tsv("fm-say", path, o.voice, &sg) != 0 ||
        speak_check_tsv("fm-say", path, visemes, &sg, &read_back) != 0)
        goto done;
    printf("wrote %s (%zu phonemes; fm_track_load reads it back as %u, the same)\n", path, sg.count,
           read_back);

    int frames = (int)ceil(duration * o.fps) + (int)lround(REST_SECONDS * o.fps);
    if (render(&o, face, track, frames, &tm) != 0)
        goto done;
    printf("wrote %s/frame-00001.png ... frame-%05d.png (%d frames, %dx%d, %d fps)\n", o.folder,
           frames, frames, o.width, o.height, o.fps);

    char ffmpeg[PATH_SIZE];
    const char *video = "not made (--no-video)";
    if (o.video && cli_find_program("ffmpeg", ffmpeg) != 0) {
        video = "not made (no ffmpeg on PATH)";
    } else if (o.video) {
        const char *codec = NULL;
        t0 = now_seconds();
        if (encode_video(ffmpeg, &o, &codec) != 0 ||
            speak_join_path("fm-say", path, o.folder, "say.mp4") != 0)
            goto done;
        tm.encoding = now_seconds() - t0;
        printf("wrote %s (%s, aac)\n", path, codec);
        video = "say.mp4";
    }

    printf("fm-say: %zu phonemes from %zu espeak-ng events (%zu empty skipped, %zu unmapped, "
           "%zu refused), %.3f s of speech, %d frames; video %s\n",
           sg.count, s.event_count, sg.skipped, sg.unmapped, sg.refused, duration, frames, video);
    if (sg.unmapped) {
        printf("fm-say: unmapped espeak-ng mnemonics (spoken as silence):");
        for (size_t i = 0; i < sg.unmapped_distinct; i++)
            printf(" '%s'", sg.unmapped_names[i]);
        printf("\n");
    }
    printf("fm-say: event times %s\n", s.exact_times == s.event_count
                                           ? "from espeak-ng's sample positions (exact)"
                                           : "partly from whole milliseconds (audio_position)");
    printf("time: synthesis %.1f ms, evaluation %.1f ms (%.1f us a frame), drawing %.1f ms, PNG "
           "writing %.1f ms, video encoding %.1f ms\n",
           1e3 * tm.synthesis, 1e3 * tm.evaluation, 1e6 * tm.evaluation / frames, 1e3 * tm.drawing,
           1e3 * tm.writing, 1e3 * tm.encoding);
    status = 0;
done:
    free(sg.items);
    speech_free(&s);
    fm_track_destroy(track); /* before the face: it refers to the face's visemes */
    fm_face_destroy(face);
    fm_phonemes_destroy(own_phonemes);
    fm_expressions_destroy(own_expressions);
    fm_rig_destroy(own_rig);
    return status;
}
