/* fm-sync: recorded speech in, talking face out (lip sync from audio).
 *
 * Reads a WAV file (fm_audio_load: mono or stereo, 8 to 32-bit integers or floats, any rate,
 * resampled to the 16 kHz PocketSphinx takes) and listens to it (listen.c): with a transcript
 * (--text, or --dialog FILE as Rhubarb Lip Sync takes it) the transcript's phonemes are aligned
 * to the audio; without one, phonemes are recognised freely, or with --stream fed to the
 * recogniser 100 ms at a time as from a microphone, each pushed into a live track once
 * settled (the latency is printed). Writes into the output folder:
 *   phonemes.tsv   the library's TSV track format (read back with fm_track_load to check it);
 *   rhubarb.tsv    Rhubarb Lip Sync's TSV output (mouth shapes A-H and X), and
 *   rhubarb.json   its JSON output, so that a Rhubarb pipeline can switch (both read back);
 * and, unless --no-video, one PNG per frame of the built-in face talking to the track
 * (shaded by render.c, or with --wire a wire frame by face_view.c) and, when ffmpeg is on PATH,
 * sync.mp4 with the audio. Prints what it found and where
 * the time went.
 *
 * usage: fm-sync speech.wav [--text "transcript" | --dialog file.txt] [-o folder] [--fps N]
 *                [--size WxH] [--no-video] [--wire] [--stream]
 * The output folder defaults to fm-sync. Exit status: 0 on success, 1 on a failure, 2 on bad
 * usage. */
#define _POSIX_C_SOURCE 200809L

#include <facemuscle/facemuscle.h>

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
#include "listen.h"
#include "render.h"

#define PROGRAM "fm-sync"
#define REST_SECONDS 0.2  /* frames after the audio ends, so the face comes to rest */
#define STREAM_CHUNK 1600 /* samples fed at a time with --stream: 100 ms */

typedef struct options {
    const char *wav;
    const char *text, *dialog; /* the transcript, or the file holding it; NULL for none */
    const char *folder;
    int fps, width, height, video, stream, wire;
} options;

static const char HELP[] =
    "usage: fm-sync [options] speech.wav\n"
    "Listens to recorded speech with PocketSphinx and animates the built-in face to it: writes\n"
    "phonemes.tsv (the timed phonemes), rhubarb.tsv and rhubarb.json (Rhubarb Lip Sync's\n"
    "formats), frame-00001.png ... (front and three-quarter views, shaded) and, when ffmpeg is\n"
    "on PATH, sync.mp4 with the audio, into the output folder (default: fm-sync).\n"
    "  --text \"TRANSCRIPT\"   what is said: its phonemes are aligned to the audio (better)\n"
    "  --dialog FILE         the transcript from a text file\n"
    "  --stream              no transcript: recognise 100 ms at a time, as from a microphone,\n"
    "                        and print the latency\n"
    "  -o FOLDER             the output folder (default: fm-sync)\n"
    "  --fps N               video frames per second, 1..120 (default: 30)\n"
    "  --size WxH            frame size in pixels, each 64..4096 (default: 640x360)\n"
    "  --no-video            write no frames and no video (the tracks only)\n"
    "  --wire                wire frames instead of shaded pictures\n"
    "  -h, --help            show this and exit\n"
    "The WAV may be mono or stereo, 8 to 32-bit PCM or float, at any sample rate.\n";

static int usage(const char *why, const char *what)
{
    fprintf(stderr, PROGRAM ": %s%s%s%s\nTry 'fm-sync --help'.\n", why, what ? " (got '" : "",
            what ? what : "", what ? "')" : "");
    return 2;
}

/* Returns 0, -1 when help was printed, or 2 after a usage message. */
static int parse_options(int argc, char **argv, options *o)
{
    memset(o, 0, sizeof *o);
    o->folder = PROGRAM;
    o->fps = 30;
    o->width = 640;
    o->height = 360;
    o->video = 1;
    int options_done = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (options_done || a[0] != '-' || strcmp(a, "-") == 0) {
            if (o->wav)
                return usage("one WAV file at a time", a);
            o->wav = a;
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
        if (strcmp(a, "--stream") == 0) {
            o->stream = 1;
            continue;
        }
        if (strcmp(a, "--wire") == 0) {
            o->wire = 1;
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
        int known = strcmp(name, "--text") == 0 || strcmp(name, "--dialog") == 0 ||
                    strcmp(name, "-o") == 0 || strcmp(name, "--fps") == 0 ||
                    strcmp(name, "--size") == 0;
        if (!known)
            return usage("unknown option", a);
        if (eq)
            value = eq + 1;
        else if (i + 1 < argc)
            value = argv[++i];
        if (!value) {
            fprintf(stderr, PROGRAM ": %s needs a value\nTry 'fm-sync --help'.\n", name);
            return 2;
        }
        if (strcmp(name, "--text") == 0) {
            o->text = value;
        } else if (strcmp(name, "--dialog") == 0) {
            o->dialog = value;
        } else if (strcmp(name, "-o") == 0) {
            if (!value[0])
                return usage("-o wants a folder", value);
            o->folder = value;
        } else if (strcmp(name, "--fps") == 0) {
            if ((o->fps = cli_parse_int(value, 1, 120)) < 0)
                return usage("--fps wants 1..120", value);
        } else if (cli_parse_size(value, 64, 4096, &o->width, &o->height) != 0) {
            return usage("--size wants WxH, each 64..4096", value);
        }
    }
    if (!o->wav)
        return usage("no WAV file to listen to", NULL);
    if (o->text && o->dialog)
        return usage("--text and --dialog both give the transcript: give one", NULL);
    if (o->stream && (o->text || o->dialog))
        return usage("--stream recognises freely: it takes no transcript", NULL);
    if (o->text && !o->text[0])
        return usage("the transcript is empty", NULL);
    return 0;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int join(char out[CLI_PATH_SIZE], const char *folder, const char *name)
{
    int n = snprintf(out, CLI_PATH_SIZE, "%s/%s", folder, name);
    if (n < 0 || n >= CLI_PATH_SIZE) {
        fprintf(stderr, PROGRAM ": the path %s/%s is too long\n", folder, name);
        return 1;
    }
    return 0;
}

/* Listens with --stream: 100 ms at a time, each settled phone pushed into the live track at
 * once (as a microphone's would be). 0, or 1 after a message. */
static int listen_streaming(listener *l, const float *samples, size_t n, fm_track *track,
                            listen_phones *phones)
{
    size_t pushed = 0;
    for (size_t i = 0; i <= n; i += STREAM_CHUNK) {
        size_t chunk = n - i < STREAM_CHUNK ? n - i : STREAM_CHUNK;
        int r = i == 0 ? listen_stream_begin(l) : 0;
        if (r == 0)
            r = i < n ? listen_stream_feed(l, samples + i, chunk, phones)
                      : listen_stream_end(l, phones);
        for (; r == 0 && pushed < phones->count; pushed++) {
            fm_error err;
            const listen_phone *p = &phones->items[pushed];
            if (fm_track_add_phoneme(track, p->start, p->end, p->phoneme, 1.0f, &err) != FM_OK) {
                fprintf(stderr, PROGRAM ": %s\n", err.message);
                r = 1;
            }
        }
        if (r != 0)
            return 1;
        if (i >= n)
            break;
    }
    return 0;
}

/* Reads a written track file back (fm_track_load) into a fresh track: 0 and its phoneme
 * count in *count, or 1 after a message. */
static int read_back(const fm_phonemes *visemes, const char *path, int32_t format, uint32_t *count)
{
    fm_track *t = NULL;
    fm_error err;
    int status = 0;
    if (fm_track_create(visemes, NULL, &t, &err) != FM_OK ||
        fm_track_load(t, path, format, &err) != FM_OK) {
        fprintf(stderr, PROGRAM ": reading %s back failed: %s\n", path, err.message);
        status = 1;
    }
    fm_track_info info = {.struct_size = sizeof info};
    fm_track_get_info(t, &info);
    *count = info.phoneme_count;
    fm_track_destroy(t);
    return status;
}

/* Draws and writes every frame, removing those of an earlier, longer run. 0, or 1 after a
 * message. */
static int render(const options *o, fm_face *face, const fm_track *track, int frames)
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
    fm_face_get_info(face, &info);
    fm_rig_get_info(info.rig, &rig);
    fm_rig_report report = {.struct_size = sizeof report};
    fm_rig_get_report(info.rig, &report);
    float *positions = malloc((size_t)info.vertex_count * 3 * sizeof(float));
    float *normals = malloc((size_t)info.vertex_count * 3 * sizeof(float));
    int status = 0;
    int ready = positions && normals;
    if (ready && o->wire)
        ready = face_view_init(&view, rig.mesh, o->width, o->height) == 0 &&
                canvas_init(&c, o->width, o->height) == 0;
    else if (ready)
        ready = (shaded = renderer_create(rig.mesh, o->width, o->height)) != NULL &&
                (!(report.scale > 0.0f) ||
                 renderer_set_axes(shaded, report.left, report.up, report.forward) == 0) &&
                render_image_init(&image, o->width, o->height) == 0;
    if (!ready) {
        fprintf(stderr, PROGRAM ": cannot allocate a %dx%d frame\n", o->width, o->height);
        status = 1;
    }
    char path[CLI_PATH_SIZE], name[32];
    for (int i = 0; i < frames && status == 0; i++) {
        fm_error err;
        fm_result r = fm_face_set_track(face, track, (double)i / o->fps, &err);
        if (r != FM_OK ||
            (r = fm_face_evaluate_normals(face, positions, 12, normals, 12)) != FM_OK) {
            fprintf(stderr, PROGRAM ": frame %d: %s\n", i + 1,
                    r != FM_OK && err.message[0] ? err.message : fm_result_string(r));
            status = 1;
            break;
        }
        if (o->wire)
            face_view_draw(&view, &c, positions);
        else
            renderer_draw(shaded, &image, positions, normals);
        snprintf(name, sizeof name, "frame-%05d.png", i + 1);
        if (join(path, o->folder, name) != 0) {
            status = 1;
        } else if ((o->wire ? png_write(path, &c, palette)
                            : png_write_rgb(path, image.width, image.height, image.rgb)) != 0) {
            fprintf(stderr, PROGRAM ": cannot write %s\n", path);
            status = 1;
        }
    }
    for (int i = frames; status == 0; i++) {
        snprintf(name, sizeof name, "frame-%05d.png", i + 1);
        if (join(path, o->folder, name) != 0 || remove(path) != 0)
            break;
    }
    canvas_free(&c);
    face_view_free(&view);
    renderer_destroy(shaded);
    render_image_free(&image);
    free(positions);
    free(normals);
    return status;
}

int main(int argc, char **argv)
{
    options o;
    int status = parse_options(argc, argv, &o);
    if (status != 0)
        return status < 0 ? 0 : status;
    double t_start = now_seconds();
    fm_error err;
    fm_audio *audio = NULL;
    listener *l = NULL;
    fm_face *face = NULL;
    fm_track *track = NULL;
    listen_phones phones;
    listen_cues cues;
    memset(&phones, 0, sizeof phones);
    memset(&cues, 0, sizeof cues);
    char *dialog = NULL, path[CLI_PATH_SIZE];
    status = 1;

    fm_audio_desc ad;
    fm_audio_desc_default(&ad);
    ad.sample_rate = LISTEN_RATE;
    if (fm_audio_load(o.wav, &ad, &audio, &err) != FM_OK) {
        fprintf(stderr, PROGRAM ": %s\n", err.message);
        goto done;
    }
    fm_audio_info ai = {.struct_size = sizeof ai};
    fm_audio_get_info(audio, &ai);
    const char *transcript = o.text;
    if (o.dialog && !(transcript = dialog = listen_read_dialog(PROGRAM, o.dialog)))
        goto done;

    fm_face_desc fd;
    fm_face_desc_default(&fd); /* the ready face, with its expressions and visemes */
    fm_face_info info = {.struct_size = sizeof info};
    if (fm_face_create(&fd, &face, &err) != FM_OK ||
        (fm_face_get_info(face, &info), fm_track_create(info.phonemes, NULL, &track, &err)) !=
            FM_OK) {
        fprintf(stderr, PROGRAM ": %s\n", err.message);
        goto done;
    }
    listen_options lo;
    memset(&lo, 0, sizeof lo);
    lo.quiet = 1;
    double t0 = now_seconds();
    if (!(l = listen_create(PROGRAM, &lo)))
        goto done;
    double t_load = now_seconds() - t0;
    t0 = now_seconds();
    size_t unknown = 0;
    const char *how = transcript ? "aligned to the transcript"
                      : o.stream ? "recognised, streaming"
                                 : "recognised";
    if (o.stream) {
        if (listen_streaming(l, ai.samples, ai.sample_count, track, &phones) != 0)
            goto done;
    } else {
        int r = transcript
                    ? listen_align(l, ai.samples, ai.sample_count, transcript, &phones, &unknown)
                    : listen_recognise(l, ai.samples, ai.sample_count, &phones);
        if (r != 0)
            goto done;
        for (size_t i = 0; i < phones.count; i++) {
            const listen_phone *p = &phones.items[i];
            if (fm_track_add_phoneme(track, p->start, p->end, p->phoneme, 1.0f, &err) != FM_OK) {
                fprintf(stderr, PROGRAM ": %s\n", err.message);
                goto done;
            }
        }
    }
    double t_listen = now_seconds() - t0;

    if (mkdir(o.folder, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, PROGRAM ": cannot create %s: %s\n", o.folder, strerror(errno));
        goto done;
    }
    uint32_t back = 0, back_tsv = 0, back_json = 0;
    if (join(path, o.folder, "phonemes.tsv") != 0 ||
        listen_write_tsv(PROGRAM, path, &phones, o.wav) != 0 ||
        read_back(info.phonemes, path, FM_TRACK_FORMAT_TSV, &back) != 0)
        goto done;
    if (back != phones.count) {
        fprintf(stderr, PROGRAM ": %s reads back as %u phonemes, not %zu\n", path, back,
                phones.count);
        goto done;
    }
    printf("wrote %s (%zu phonemes; fm_track_load reads them all back)\n", path, phones.count);
    if (listen_rhubarb_cues(PROGRAM, &phones, &cues) != 0 ||
        join(path, o.folder, "rhubarb.tsv") != 0 ||
        listen_write_rhubarb_tsv(PROGRAM, path, &cues) != 0 ||
        read_back(info.phonemes, path, FM_TRACK_FORMAT_RHUBARB_TSV, &back_tsv) != 0)
        goto done;
    printf("wrote %s (%zu cues, read back as %u segments)\n", path, cues.count, back_tsv);
    if (join(path, o.folder, "rhubarb.json") != 0 ||
        listen_write_rhubarb_json(PROGRAM, path, &cues, o.wav, ai.duration) != 0 ||
        read_back(info.phonemes, path, FM_TRACK_FORMAT_RHUBARB_JSON, &back_json) != 0)
        goto done;
    printf("wrote %s (%zu cues, read back as %u segments)\n", path, cues.count, back_json);

    const char *video = "not made (--no-video)";
    int frames = 0;
    double t_render = 0.0, t_encode = 0.0;
    if (o.video) {
        t0 = now_seconds();
        frames = (int)ceil(ai.duration * o.fps) + (int)lround(REST_SECONDS * o.fps);
        if (render(&o, face, track, frames) != 0)
            goto done;
        t_render = now_seconds() - t0;
        printf("wrote %s/frame-00001.png ... frame-%05d.png (%d frames, %dx%d, %d fps)\n", o.folder,
               frames, frames, o.width, o.height, o.fps);
        char ffmpeg[CLI_PATH_SIZE];
        if (cli_find_program("ffmpeg", ffmpeg) != 0) {
            video = "not made (no ffmpeg on PATH)";
        } else {
            const char *codec = NULL;
            t0 = now_seconds();
            if (join(path, o.folder, "sync.mp4") != 0)
                goto done;
            int r = cli_encode_mp4(PROGRAM, ffmpeg, o.folder, o.fps, o.wav, path, &codec);
            if (r < 0)
                fprintf(stderr, PROGRAM ": a path is too long for ffmpeg\n");
            if (r != 0)
                goto done;
            t_encode = now_seconds() - t0;
            printf("wrote %s (%s, aac)\n", path, codec);
            video = "sync.mp4";
        }
    }

    printf(PROGRAM ": %zu phonemes %s", phones.count, how);
    if (unknown)
        printf(" (%zu words spelt by espeak-ng)", unknown);
    printf(" in %.3f s of audio (%u Hz, %u channel%s, %u-bit %s); video %s\n", ai.duration,
           ai.source_rate, ai.source_channels, ai.source_channels == 1 ? "" : "s", ai.source_bits,
           ai.source_encoding == FM_AUDIO_FLOAT ? "float" : "PCM", video);
    if (o.stream) {
        double mean, max;
        listen_stream_latency(l, &mean, &max);
        printf(
            PROGRAM ": streaming latency from the end of a phoneme to the face: mean %.0f "
                    "ms, at most %.0f ms (fed %d ms at a time; a phoneme is final %.0f ms after it "
                    "ends)\n",
            1e3 * mean, 1e3 * max, 1000 * STREAM_CHUNK / LISTEN_RATE, 1e3 * LISTEN_STREAM_MARGIN);
    }
    printf("time: model %.0f ms, listening %.0f ms (%.2f x real time), frames %.0f ms, video "
           "%.0f ms, all %.0f ms\n",
           1e3 * t_load, 1e3 * t_listen, ai.duration > 0 ? t_listen / ai.duration : 0.0,
           1e3 * t_render, 1e3 * t_encode, 1e3 * (now_seconds() - t_start));
    status = 0;
done:
    listen_cues_free(&cues);
    listen_phones_free(&phones);
    listen_destroy(l);
    fm_track_destroy(track); /* before the face: it refers to the face's visemes */
    fm_face_destroy(face);
    fm_audio_destroy(audio);
    free(dialog);
    return status;
}
