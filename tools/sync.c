/* facemuscle sync: recorded speech in, talking face out (what fm-sync does): PocketSphinx
 * listens to a WAV file, aligned to its transcript or recognising freely, and the face talks.
 * Writes phonemes.tsv, rhubarb.tsv, rhubarb.json, the frames and, with ffmpeg on PATH,
 * sync.mp4. Built with PocketSphinx only when it was found (FM_TOOL_LISTEN); otherwise it says
 * so. */
#include "tool.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#ifdef FM_TOOL_LISTEN
#include "image_write.h"
#include "listen.h"
#endif

#define REST_SECONDS 0.2      /* frames after the audio ends, so the face comes to rest */
#define STREAM_CHUNK 1600     /* samples fed at a time with --stream: 100 ms at 16 kHz */

const char TOOL_HELP_SYNC[] =
    "usage: facemuscle sync [options] SPEECH.wav -o FOLDER\n"
    "Listens to recorded speech with PocketSphinx and animates the face to it: writes\n"
    "phonemes.tsv (the timed phonemes, the library's TSV track format), rhubarb.tsv and\n"
    "rhubarb.json (Rhubarb Lip Sync's formats), frame-00001.png ... (wire frames) and, when\n"
    "ffmpeg is on PATH, sync.mp4 with the audio, into FOLDER (made if needed). The WAV may be\n"
    "mono or stereo, 8 to 32-bit PCM or float, at any rate. Only when the tool was built with\n"
    "PocketSphinx; otherwise it says so (exit 1).\n"
    "  --text \"TRANSCRIPT\"     what is said: its phonemes are aligned to the audio (better)\n"
    "  --dialog FILE           the transcript from a text file\n"
    "  --stream                no transcript: recognise 100 ms at a time, as from a\n"
    "                          microphone, and report the latency\n"
    "  --fps N                 video frames per second, 1..120 (default: 30)\n"
    "  --no-video              write no frames and no video (the tracks only)\n"
    "  --mesh M --landmarks L  your own face mesh, as for render\n"
    "  --rig R                 a rig file, as for render\n"
    "  --detail N              detail of the built-in face, 1..3 (default: 2)\n"
    "  --expression NAME[=W]   an expression held while talking; repeatable\n"
    "  --au NAME[=V]           an action unit held while talking; repeatable\n"
    "  --size WxH              frame size in pixels, each 16..4096 (default: 640x360)\n"
    "  -o FOLDER               the output folder (required)\n"
    "  -q, --quiet             no progress; errors only\n";

#ifndef FM_TOOL_LISTEN

int tool_sync(int argc, char **argv)
{
    (void)argc;
    (void)argv;
    return tool_error("sync", "this facemuscle was built without PocketSphinx (build it with "
                              "apt-get install libpocketsphinx-dev pocketsphinx-en-us)");
}

#else

typedef struct sync_options {
    tool_options o;
    const char *wav, *text, *dialog, *fps_text;
    int fps, no_video, stream;
} sync_options;

static int parse(int argc, char **argv, sync_options *s)
{
    memset(s, 0, sizeof *s);
    tool_options_init(&s->o, "sync");
    const tool_own_option own[] = {
        {"--text", NULL, &s->text},         {"--dialog", NULL, &s->dialog},
        {"--fps", NULL, &s->fps_text},      {"--stream", &s->stream, NULL},
        {"--no-video", &s->no_video, NULL}, {NULL, NULL, NULL}};
    int status = tool_parse_args(&s->o, TOOL_TAKES_FACE | TOOL_TAKES_INPUTS | TOOL_TAKES_SIZE, own,
                                 argc, argv, &s->wav, "WAV file");
    if (status != 0)
        return status;
    s->fps = 30;
    if (s->fps_text && (s->fps = cli_parse_int(s->fps_text, 1, 120)) < 0)
        return tool_usage(s->o.sub, "--fps wants 1..120 (got '%s')", s->fps_text);
    if (!s->wav)
        return tool_usage(s->o.sub, "no WAV file to listen to");
    if (s->text && s->dialog)
        return tool_usage(s->o.sub, "--text and --dialog both give the transcript: give one");
    if (s->stream && (s->text || s->dialog))
        return tool_usage(s->o.sub, "--stream recognises freely: it takes no transcript");
    if (s->text && !s->text[0])
        return tool_usage(s->o.sub, "the transcript is empty");
    if (!s->o.output)
        return tool_usage(s->o.sub, "no output folder: give -o FOLDER");
    if (strcmp(s->o.output, "-") == 0)
        return tool_usage(s->o.sub, "sync writes several files: -o wants a folder, not -");
    return tool_options_check(&s->o);
}

/* Listens as --stream asks (chunk by chunk, each settled phone into the track at once) or
 * all at once, and fills the track. 0 or TOOL_FAIL after a message. */
static int hear(const sync_options *s, listener *l, const fm_audio_info *ai, const char *transcript,
                fm_track *track, listen_phones *phones, size_t *unknown)
{
    size_t pushed = 0;
    if (!s->stream) {
        int r = transcript
                    ? listen_align(l, ai->samples, ai->sample_count, transcript, phones, unknown)
                    : listen_recognise(l, ai->samples, ai->sample_count, phones);
        if (r != 0)
            return TOOL_FAIL;
    } else if (listen_stream_begin(l) != 0) {
        return TOOL_FAIL;
    }
    for (size_t i = 0; i <= ai->sample_count; i += STREAM_CHUNK) {
        if (s->stream) {
            size_t n = ai->sample_count - i < STREAM_CHUNK ? ai->sample_count - i : STREAM_CHUNK;
            int r = i < ai->sample_count ? listen_stream_feed(l, ai->samples + i, n, phones)
                                         : listen_stream_end(l, phones);
            if (r != 0)
                return TOOL_FAIL;
        }
        for (; pushed < phones->count; pushed++) {
            const listen_phone *p = &phones->items[pushed];
            fm_error err;
            if (fm_track_add_phoneme(track, p->start, p->end, p->phoneme, 1.0f, &err) != FM_OK)
                return tool_error(s->o.sub, "%s", err.message);
        }
        if (!s->stream || i >= ai->sample_count)
            break;
    }
    return 0;
}

/* Reads a written track file back into a fresh track: 0 and its phoneme count, or TOOL_FAIL. */
static int read_back(const sync_options *s, const fm_phonemes *visemes, const char *path,
                     int32_t format, uint32_t *count)
{
    fm_track *t = NULL;
    fm_error err;
    int status = 0;
    if (fm_track_create(visemes, NULL, &t, &err) != FM_OK ||
        fm_track_load(t, path, format, &err) != FM_OK)
        status = tool_error(s->o.sub, "reading %s back failed: %s", path, err.message);
    fm_track_info info = {.struct_size = sizeof info};
    fm_track_get_info(t, &info);
    *count = info.phoneme_count;
    fm_track_destroy(t);
    return status;
}

/* Draws every frame as frame-NNNNN.png in the folder, and removes the frames of an earlier,
 * longer run. */
static int draw_frames(const sync_options *s, tool_face *f, const fm_track *track, int frames)
{
    tool_picture *p = tool_picture_open(&s->o, f);
    if (!p)
        return TOOL_FAIL;
    char path[TOOL_PATH_SIZE];
    int status = 0, tty = !s->o.quiet && isatty(STDERR_FILENO);
    for (int i = 0; i < frames && status == 0; i++) {
        fm_error err;
        if ((status = tool_face_apply_inputs(&s->o, f)) != 0)
            break;
        if (fm_face_set_track(f->face, track, (double)i / s->fps, &err) != FM_OK) {
            status = tool_error(s->o.sub, "frame %d: %s", i + 1, err.message);
            break;
        }
        const canvas *c = tool_picture_draw(p, f);
        int n = snprintf(path, sizeof path, "%s/frame-%05d.png", s->o.output, i + 1);
        if (!c)
            status = TOOL_FAIL;
        else if (n < 0 || n >= (int)sizeof path)
            status = tool_error(s->o.sub, "the folder's name is too long: %s", s->o.output);
        else if (png_write(path, c, NULL) != 0)
            status = tool_error(s->o.sub, "cannot write %s", path);
        if (tty)
            fprintf(stderr, "\rfacemuscle sync: frame %d/%d", i + 1, frames);
    }
    if (tty)
        fputc('\n', stderr);
    for (int i = frames; status == 0; i++) {
        int n = snprintf(path, sizeof path, "%s/frame-%05d.png", s->o.output, i + 1);
        if (n < 0 || n >= (int)sizeof path || remove(path) != 0)
            break;
    }
    tool_picture_close(p);
    return status;
}

/* folder/name into out, or TOOL_FAIL after a message. */
static int join(const sync_options *s, char out[TOOL_PATH_SIZE], const char *name)
{
    int n = snprintf(out, TOOL_PATH_SIZE, "%s/%s", s->o.output, name);
    if (n < 0 || n >= TOOL_PATH_SIZE)
        return tool_error(s->o.sub, "the path %s/%s is too long", s->o.output, name);
    return 0;
}

int tool_sync(int argc, char **argv)
{
    sync_options s;
    int status = parse(argc, argv, &s);
    if (status != 0)
        return status;
    const char *prog = "facemuscle sync", *folder = s.o.output;
    tool_face f;
    if ((status = tool_face_open(&s.o, &f)) != 0)
        return status;
    double t0 = tool_now();
    fm_audio *audio = NULL;
    listener *l = NULL;
    fm_track *track = NULL;
    listen_phones phones;
    listen_cues cues;
    memset(&phones, 0, sizeof phones);
    memset(&cues, 0, sizeof cues);
    char *dialog = NULL, path[TOOL_PATH_SIZE], ffmpeg[TOOL_PATH_SIZE];
    fm_error err;
    status = TOOL_FAIL;
    fm_audio_desc ad;
    fm_audio_desc_default(&ad);
    ad.sample_rate = LISTEN_RATE;
    if (fm_audio_load(s.wav, &ad, &audio, &err) != FM_OK) {
        tool_error(s.o.sub, "%s", err.message);
        goto done;
    }
    fm_audio_info ai = {.struct_size = sizeof ai};
    fm_audio_get_info(audio, &ai);
    const char *transcript = s.text;
    if (s.dialog && !(transcript = dialog = listen_read_dialog(prog, s.dialog)))
        goto done;
    if (fm_track_create(f.visemes, NULL, &track, &err) != FM_OK) {
        tool_error(s.o.sub, "%s", err.message);
        goto done;
    }
    listen_options lo;
    memset(&lo, 0, sizeof lo);
    lo.quiet = 1;
    size_t unknown = 0;
    if (!(l = listen_create(prog, &lo)) ||
        hear(&s, l, &ai, transcript, track, &phones, &unknown) != 0)
        goto done;
    if (mkdir(folder, 0777) != 0 && errno != EEXIST) {
        tool_error(s.o.sub, "cannot create %s: %s", folder, strerror(errno));
        goto done;
    }
    uint32_t back = 0, back_tsv = 0, back_json = 0;
    if (join(&s, path, "phonemes.tsv") != 0 || listen_write_tsv(prog, path, &phones, s.wav) != 0 ||
        read_back(&s, f.visemes, path, FM_TRACK_FORMAT_TSV, &back) != 0)
        goto done;
    if (back != phones.count) {
        tool_error(s.o.sub, "%s reads back as %u phonemes, not %zu", path, back, phones.count);
        goto done;
    }
    if (listen_rhubarb_cues(prog, &phones, &cues) != 0 || join(&s, path, "rhubarb.tsv") != 0 ||
        listen_write_rhubarb_tsv(prog, path, &cues) != 0 ||
        read_back(&s, f.visemes, path, FM_TRACK_FORMAT_RHUBARB_TSV, &back_tsv) != 0 ||
        join(&s, path, "rhubarb.json") != 0 ||
        listen_write_rhubarb_json(prog, path, &cues, s.wav, ai.duration) != 0 ||
        read_back(&s, f.visemes, path, FM_TRACK_FORMAT_RHUBARB_JSON, &back_json) != 0)
        goto done;
    int frames = 0;
    const char *video = "no frames or video (--no-video)";
    if (!s.no_video) {
        frames = (int)ceil(ai.duration * s.fps) + (int)lround(REST_SECONDS * s.fps);
        if (draw_frames(&s, &f, track, frames) != 0)
            goto done;
        video = "no video (no ffmpeg on PATH)";
        if (cli_find_program("ffmpeg", ffmpeg) == 0) {
            if (join(&s, path, "sync.mp4") != 0 ||
                tool_write_mp4(s.o.sub, ffmpeg, folder, s.fps, s.wav, path) != 0)
                goto done;
            video = "sync.mp4";
        }
    }
    tool_note(s.o.sub, s.o.quiet,
              "wrote %s: phonemes.tsv (%zu phonemes %s%s), rhubarb.tsv and rhubarb.json (%zu "
              "cues), %d frames, %s; %.3f s of audio in %.2f s",
              folder, phones.count,
              transcript ? "aligned to the transcript"
              : s.stream ? "streamed"
                         : "recognised",
              unknown ? ", some words spelt by espeak-ng" : "", cues.count, frames, video,
              ai.duration, tool_now() - t0);
    if (s.stream) {
        double mean, max;
        listen_stream_latency(l, &mean, &max);
        tool_note(s.o.sub, s.o.quiet,
                  "streaming latency from the end of a phoneme to the face: mean %.0f ms, at "
                  "most %.0f ms (fed 100 ms at a time)",
                  1e3 * mean, 1e3 * max);
    }
    status = 0;
done:
    listen_cues_free(&cues);
    listen_phones_free(&phones);
    listen_destroy(l);
    fm_track_destroy(track);
    fm_audio_destroy(audio);
    free(dialog);
    tool_face_close(&f);
    return status;
}

#endif
