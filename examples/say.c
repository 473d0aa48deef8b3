/* fm-say: text in, talking face out.
 *
 * Speaks the text with espeak-ng's library, keeping its audio and its phoneme events; writes
 * the audio as speech.wav and the phonemes, mapped to the library's ARPAbet set, as a timed
 * phoneme track (phonemes.tsv, the library's TSV track format, read back with fm_track_load
 * to check it). Then drives the ready face (the built-in face with its rig, expressions and
 * visemes, made in one call) with that track, optionally holding an expression while it
 * talks, and draws one wire-frame PNG per video frame (front and three-quarter views, drawn by
 * face_view.c as fm-demo draws them). When ffmpeg is on PATH, it joins the frames and the audio
 * into say.mp4. Prints what it wrote and where the time went.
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
 * The output folder defaults to fm-say. Exit status: 0 on success, 1 on a failure, 2 on bad
 * usage. */
#define _POSIX_C_SOURCE 200809L

#include <facemuscle/facemuscle.h>

#include <espeak-ng/speak_lib.h>

#include <errno.h>
#include <math.h>
#include <spawn.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "canvas.h"
#include "face_view.h"
#include "image_write.h"
#include "own_mesh.h"

extern char **environ;

#define REST_SECONDS 0.2     /* frames after the audio ends, so the face comes to rest */
#define EVENT_TIME_SLACK 2.0 /* ms: how far `sample` may stray from audio_position */
#define MAX_UNMAPPED 32      /* distinct unmapped mnemonics remembered for the summary */
#define PATH_SIZE 4096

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
} options;

static const char HELP[] =
    "usage: fm-say [options] \"text to speak\" [output-folder]\n"
    "Speaks the text with espeak-ng and animates the built-in face to it: writes speech.wav,\n"
    "phonemes.tsv (the timed phonemes), frame-00001.png ... (front and three-quarter wire\n"
    "frames) and, when ffmpeg is on PATH, say.mp4 with the audio, into the output folder\n"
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
    "  -h, --help            show this and exit\n"
    "Put -- before a text that starts with '-'.\n";

/* Prints why to stderr with a pointer to --help, and gives the exit status for bad usage. */
static int usage(const char *why, const char *what)
{
    fprintf(stderr, "fm-say: %s%s%s%s\nTry 'fm-say --help'.\n", why, what ? " (got '" : "",
            what ? what : "", what ? "')" : "");
    return 2;
}

/* A whole decimal integer in [lo, hi], or -1 when it is not one. */
static int parse_int(const char *s, int lo, int hi)
{
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (end == s || *end != '\0' || errno != 0 || v < lo || v > hi)
        return -1;
    return (int)v;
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
            if ((o->rate = parse_int(value, espeakRATE_MINIMUM, espeakRATE_MAXIMUM)) < 0)
                return usage("--rate wants words per minute, 80..450", value);
        } else if (strcmp(name, "--fps") == 0) {
            if ((o->fps = parse_int(value, 1, 120)) < 0)
                return usage("--fps wants 1..120", value);
        } else if (strcmp(name, "--mesh") == 0) {
            o->mesh = value;
        } else if (strcmp(name, "--landmarks") == 0) {
            o->landmarks = value;
        } else if (strcmp(name, "--detail") == 0) {
            int d = parse_int(value, 1, 3);
            if (d < 0)
                return usage("--detail wants 1, 2 or 3", value);
            o->detail = (uint32_t)d;
        } else if (strcmp(name, "--size") == 0) {
            char w[16], h[16];
            const char *x = strchr(value, 'x');
            size_t wn = x ? (size_t)(x - value) : 0;
            if (!x || wn == 0 || wn >= sizeof w || strlen(x + 1) >= sizeof h)
                return usage("--size wants WxH, each 64..4096", value);
            memcpy(w, value, wn);
            w[wn] = '\0';
            snprintf(h, sizeof h, "%s", x + 1);
            if ((o->width = parse_int(w, 64, 4096)) < 0 || (o->height = parse_int(h, 64, 4096)) < 0)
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
 * Speech synthesis: espeak-ng's audio and phoneme events, collected by its callback. */

typedef struct phoneme_event {
    double time;  /* seconds from the start of the audio */
    char name[9]; /* espeak-ng's mnemonic, NUL-terminated here */
} phoneme_event;

typedef struct speech {
    int rate; /* samples per second */
    short *samples;
    size_t sample_count, sample_capacity;
    phoneme_event *events;
    size_t event_count, event_capacity;
    size_t exact_times; /* events timed by their sample position rather than whole ms */
    double end_time;    /* of the last espeakEVENT_END or _MSG_TERMINATED, in seconds */
    int out_of_memory;
} speech;

/* The speech being collected: the callback's own pointer when espeak-ng passes none. */
static speech *collecting;

/* The array (of `size`-byte items) grown to hold `need` items, or NULL (out of memory; the
 * array is unchanged then). */
static void *grow(void *array, size_t *capacity, size_t need, size_t size)
{
    if (need <= *capacity)
        return array;
    size_t c = *capacity ? *capacity : 256;
    while (c < need)
        c *= 2;
    if (c > SIZE_MAX / size)
        return NULL;
    void *p = realloc(array, c * size);
    if (p)
        *capacity = c;
    return p;
}

/* The event's time in seconds. audio_position is whole milliseconds; `sample` (marked as for
 * internal use) is the exact sample the event belongs to, so it is used when it agrees with
 * audio_position. */
static double event_time(const speech *s, const espeak_EVENT *ev, int *exact)
{
    double by_sample = (double)ev->sample / s->rate;
    *exact = ev->sample >= 0 && fabs(1000.0 * by_sample - ev->audio_position) <= EVENT_TIME_SLACK;
    return *exact ? by_sample : 0.001 * ev->audio_position;
}

static int on_synth(short *wav, int count, espeak_EVENT *events)
{
    speech *s = events && events->user_data ? (speech *)events->user_data : collecting;
    if (wav && count > 0) {
        short *p =
            grow(s->samples, &s->sample_capacity, s->sample_count + (size_t)count, sizeof(short));
        if (!p) {
            s->out_of_memory = 1;
            return 1; /* stops synthesis */
        }
        s->samples = p;
        memcpy(s->samples + s->sample_count, wav, (size_t)count * sizeof(short));
        s->sample_count += (size_t)count;
    }
    for (const espeak_EVENT *ev = events; ev && ev->type != espeakEVENT_LIST_TERMINATED; ev++) {
        int exact;
        if (ev->type == espeakEVENT_END || ev->type == espeakEVENT_MSG_TERMINATED) {
            /* The end of a clause or of the message (synchronous output reports only the
             * former); it should coincide with the end of the audio. */
            s->end_time = fmax(s->end_time, event_time(s, ev, &exact));
        } else if (ev->type == espeakEVENT_PHONEME) {
            phoneme_event *p =
                grow(s->events, &s->event_capacity, s->event_count + 1, sizeof(phoneme_event));
            if (!p) {
                s->out_of_memory = 1;
                return 1;
            }
            s->events = p;
            phoneme_event *e = &s->events[s->event_count++];
            e->time = event_time(s, ev, &exact);
            s->exact_times += (size_t)exact;
            /* id.string is NUL-terminated only when shorter than its 8 bytes. */
            memcpy(e->name, ev->id.string, sizeof ev->id.string);
            e->name[8] = '\0';
        }
    }
    return 0;
}

static void speech_free(speech *s)
{
    free(s->samples);
    free(s->events);
    memset(s, 0, sizeof *s);
}

/* Synthesises the text into *s. Returns 0, or after a message 2 (no such voice) or 1. */
static int synthesize(const options *o, speech *s)
{
    memset(s, 0, sizeof *s);
    /* DONT_EXIT: espeak-ng would otherwise exit() when it cannot find its data. */
    int rate = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, NULL,
                                 espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT);
    if (rate <= 0) {
        fprintf(stderr, "fm-say: espeak-ng could not start (is espeak-ng-data installed?)\n");
        espeak_Terminate();
        return 1;
    }
    s->rate = rate;
    int status = 0;
    espeak_ERROR e = espeak_SetVoiceByName(o->voice);
    if (e != EE_OK) {
        fprintf(stderr, "fm-say: espeak-ng has no voice '%s' (espeak-ng --voices lists them)\n",
                o->voice);
        status = 2; /* bad usage */
    } else if (o->rate && espeak_SetParameter(espeakRATE, o->rate, 0) != EE_OK) {
        fprintf(stderr, "fm-say: espeak-ng refused the rate %d\n", o->rate);
        status = 1;
    } else {
        collecting = s;
        espeak_SetSynthCallback(on_synth);
        e = espeak_Synth(o->text, strlen(o->text) + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, NULL,
                         s);
        if (e == EE_OK)
            e = espeak_Synchronize();
        if (s->out_of_memory) {
            fprintf(stderr, "fm-say: out of memory while collecting the audio\n");
            status = 1;
        } else if (e != EE_OK) {
            fprintf(stderr, "fm-say: espeak-ng failed to speak the text (error %d)\n", (int)e);
            status = 1;
        } else if (s->sample_count == 0) {
            fprintf(stderr, "fm-say: espeak-ng made no audio of the text\n");
            status = 1;
        }
        collecting = NULL;
    }
    espeak_Terminate();
    return status;
}

/* ---------------------------------------------------------------------------------------------
 * Files. Each is written under "<path>.tmp" and renamed over path once complete. */

static int join_path(char *out, const char *folder, const char *name)
{
    int n = snprintf(out, PATH_SIZE, "%s/%s", folder, name);
    if (n < 0 || n >= PATH_SIZE) {
        fprintf(stderr, "fm-say: the path %s/%s is too long\n", folder, name);
        return -1;
    }
    return 0;
}

static FILE *open_temp(const char *path, char *temp)
{
    if (snprintf(temp, PATH_SIZE, "%s.tmp", path) >= PATH_SIZE)
        return NULL;
    return fopen(temp, "wb");
}

/* Closes f and renames temp over path when everything went well, else removes temp. */
static int finish_temp(FILE *f, const char *temp, const char *path, int ok)
{
    if (ferror(f))
        ok = 0;
    if (fclose(f) != 0)
        ok = 0;
    if (ok && rename(temp, path) != 0)
        ok = 0;
    if (!ok) {
        remove(temp);
        fprintf(stderr, "fm-say: cannot write %s: %s\n", path, strerror(errno));
    }
    return ok ? 0 : -1;
}

static void put_le16(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)((v >> 8) & 0xff);
}

static void put_le32(unsigned char *p, uint32_t v)
{
    put_le16(p, v & 0xffff);
    put_le16(p + 2, v >> 16);
}

/* RIFF/WAVE, PCM, 16-bit signed little-endian, mono. */
static int write_wav(const char *path, const speech *s)
{
    if (s->sample_count > (UINT32_MAX - 36) / 2) {
        fprintf(stderr, "fm-say: the audio is too long for a WAV file\n");
        return -1;
    }
    char temp[PATH_SIZE];
    FILE *f = open_temp(path, temp);
    if (!f) {
        fprintf(stderr, "fm-say: cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    uint32_t data_bytes = (uint32_t)(s->sample_count * 2);
    unsigned char h[44];
    memcpy(h, "RIFF", 4);
    put_le32(h + 4, 36 + data_bytes);
    memcpy(h + 8, "WAVEfmt ", 8);
    put_le32(h + 16, 16);                    /* fmt chunk size */
    put_le16(h + 20, 1);                     /* PCM */
    put_le16(h + 22, 1);                     /* channels */
    put_le32(h + 24, (uint32_t)s->rate);     /* sample rate */
    put_le32(h + 28, (uint32_t)s->rate * 2); /* bytes per second */
    put_le16(h + 32, 2);                     /* bytes per frame */
    put_le16(h + 34, 16);                    /* bits per sample */
    memcpy(h + 36, "data", 4);
    put_le32(h + 40, data_bytes);
    int ok = fwrite(h, 1, sizeof h, f) == sizeof h;
    unsigned char block[4096];
    for (size_t i = 0; ok && i < s->sample_count;) {
        size_t n = 0;
        for (; n < sizeof block / 2 && i < s->sample_count; n++, i++)
            put_le16(block + 2 * n, (uint16_t)s->samples[i]);
        ok = fwrite(block, 2, n, f) == n;
    }
    return finish_temp(f, temp, path, ok);
}

/* ---------------------------------------------------------------------------------------------
 * The phoneme track. */

typedef struct segment {
    double start, end;
    uint32_t phoneme;
    const char *mnemonic; /* espeak-ng's, in the speech's events */
} segment;

typedef struct segments {
    segment *items;
    size_t count;
    size_t unmapped, refused, skipped; /* events without a phoneme, refused by the track, empty */
    char unmapped_names[MAX_UNMAPPED][9];
    size_t unmapped_distinct;
} segments;

/* Remembers an unmapped mnemonic, warning the first time each one is seen. */
static void note_unmapped(segments *out, const char *mnemonic, const fm_error *err)
{
    out->unmapped++;
    for (size_t i = 0; i < out->unmapped_distinct; i++)
        if (strcmp(out->unmapped_names[i], mnemonic) == 0)
            return;
    fprintf(stderr, "fm-say: warning: %s; using silence\n", err->message);
    if (out->unmapped_distinct < MAX_UNMAPPED)
        memcpy(out->unmapped_names[out->unmapped_distinct++], mnemonic, 9);
}

/* espeak-ng reports a voiceless stop (p, t, k, tS) at its release burst, after the silent
 * closure that makes it; the lips, though, shut at the start of that closure. So a stop's
 * segment starts where the audio before its event last fell silent: the earliest 1 ms window,
 * going back from the event without a louder one between, whose peak is under 3% of the
 * speech's peak, at most 80 ms and half the previous segment back. */
#define CLOSURE_SEARCH_MAX 0.080
#define CLOSURE_QUIET 0.03

static int is_voiceless_stop(uint32_t phoneme)
{
    const char *n = fm_phoneme_name(phoneme);
    return !strcmp(n, "P") || !strcmp(n, "T") || !strcmp(n, "K") || !strcmp(n, "CH");
}

static double closure_start(const speech *s, double event, double earliest)
{
    int peak = 1;
    for (size_t i = 0; i < s->sample_count; i++)
        peak = abs(s->samples[i]) > peak ? abs(s->samples[i]) : peak;
    size_t window = (size_t)s->rate / 1000;
    double start = event;
    for (double t = event - 0.001; t >= earliest && t >= event - CLOSURE_SEARCH_MAX; t -= 0.001) {
        size_t first = (size_t)(t * s->rate);
        int loud = 0;
        for (size_t i = first; i < first + window && i < s->sample_count; i++)
            loud |= abs(s->samples[i]) > CLOSURE_QUIET * peak;
        if (loud)
            break;
        start = t;
    }
    return start;
}

/* Each phoneme event starts a segment that ends where the next one starts, the last at the end
 * of the audio, except that voiceless stops start at their closure (closure_start); empty
 * segments are dropped. Appends them to the track and keeps them in *out.
 * Returns 0, or 1 after a message (out of memory). */
static int build_track(const speech *s, double duration, fm_track *track, segments *out)
{
    memset(out, 0, sizeof *out);
    out->items = malloc((s->event_count ? s->event_count : 1) * sizeof(segment));
    if (!out->items) {
        fprintf(stderr, "fm-say: out of memory\n");
        return 1;
    }
    /* Where each event's segment starts: its time, or its closure for a voiceless stop. */
    double *starts = malloc((s->event_count ? s->event_count : 1) * sizeof(double));
    if (!starts) {
        fprintf(stderr, "fm-say: out of memory\n");
        return 1;
    }
    for (size_t i = 0; i < s->event_count; i++) {
        uint32_t phoneme;
        starts[i] = s->events[i].time;
        if (i > 0 && fm_phoneme_from_espeak(s->events[i].name, &phoneme, NULL) == FM_OK &&
            is_voiceless_stop(phoneme)) {
            double half_previous = 0.5 * (s->events[i - 1].time + s->events[i].time);
            starts[i] = closure_start(s, s->events[i].time, half_previous);
        }
    }
    double previous_end = 0.0;
    for (size_t i = 0; i < s->event_count; i++) {
        const phoneme_event *e = &s->events[i];
        double start = starts[i], end = i + 1 < s->event_count ? starts[i + 1] : duration;
        if (start < previous_end) /* never seen; keeps the track's order if times step back */
            start = previous_end;
        if (end > duration)
            end = duration;
        if (!(end > start)) {
            out->skipped++;
            continue;
        }
        fm_error err;
        uint32_t phoneme;
        if (fm_phoneme_from_espeak(e->name, &phoneme, &err) != FM_OK) {
            note_unmapped(out, e->name, &err);
            phoneme = FM_PHONEME_SIL;
        }
        fm_result r = fm_track_add_phoneme(track, start, end, phoneme, 1.0f, &err);
        if (r == FM_ERR_OUT_OF_MEMORY) {
            fprintf(stderr, "fm-say: %s\n", err.message);
            free(starts);
            return 1;
        }
        if (r != FM_OK) {
            fprintf(stderr, "fm-say: warning: phoneme '%s' at %.6f..%.6f s refused: %s\n", e->name,
                    start, end, err.message);
            out->refused++;
            continue;
        }
        out->items[out->count++] = (segment){start, end, phoneme, e->name};
        previous_end = end;
    }
    free(starts);
    return 0;
}

/* The library's TSV track format: "start end phoneme" in seconds, the espeak-ng mnemonic as a
 * comment. */
static int write_tsv(const char *path, const options *o, const segments *sg)
{
    char temp[PATH_SIZE];
    FILE *f = open_temp(path, temp);
    if (!f) {
        fprintf(stderr, "fm-say: cannot write %s: %s\n", path, strerror(errno));
        return -1;
    }
    fprintf(f, "# fm-say: phonemes spoken by espeak-ng (voice %s)\n", o->voice);
    fprintf(f, "# start\tend\tphoneme\t# espeak-ng mnemonic\n");
    for (size_t i = 0; i < sg->count; i++) {
        const segment *g = &sg->items[i];
        fprintf(f, "%.6f\t%.6f\t%s\t# %s\n", g->start, g->end, fm_phoneme_name(g->phoneme),
                g->mnemonic);
    }
    return finish_temp(f, temp, path, 1);
}

/* Reads phonemes.tsv back into a fresh track and compares it with what was written: the same
 * phonemes, at the same times to within the file's microseconds (and float precision, in which
 * the reader parses times). Returns 0 and the count read in *out_count, or 1 after a message. */
static int check_tsv(const char *path, const fm_phonemes *phonemes, const segments *sg,
                     uint32_t *out_count)
{
    fm_track_desc td;
    fm_track_desc_default(&td);
    fm_track *back = NULL;
    fm_error err;
    int status = 0;
    if (fm_track_create(phonemes, &td, &back, &err) != FM_OK ||
        fm_track_load(back, path, FM_TRACK_FORMAT_TSV, &err) != FM_OK) {
        fprintf(stderr, "fm-say: reading %s back failed: %s\n", path, err.message);
        status = 1;
    }
    fm_track_info info = {.struct_size = sizeof info};
    fm_track_get_info(back, &info); /* a NULL track leaves it at 0 phonemes */
    if (status == 0 && info.phoneme_count != sg->count) {
        fprintf(stderr, "fm-say: %s reads back as %u phonemes, not %zu\n", path, info.phoneme_count,
                sg->count);
        status = 1;
    }
    for (uint32_t i = 0; status == 0 && i < sg->count; i++) {
        fm_timed_phoneme p;
        fm_track_get_phoneme(back, i, &p);
        const segment *g = &sg->items[i];
        double tolerance = 1e-6 + 1e-7 * g->end; /* the file's digits, then float's 24 bits */
        if (p.phoneme != g->phoneme || fabs(p.start - g->start) > tolerance ||
            fabs(p.end - g->end) > tolerance) {
            fprintf(stderr, "fm-say: %s line %u reads back as %s %.6f..%.6f, not %s %.6f..%.6f\n",
                    path, i + 3, fm_phoneme_name(p.phoneme), p.start, p.end,
                    fm_phoneme_name(g->phoneme), g->start, g->end);
            status = 1;
        }
    }
    *out_count = info.phoneme_count;
    fm_track_destroy(back);
    return status;
}

/* ---------------------------------------------------------------------------------------------
 * Video: ffmpeg, when it is on PATH. */

/* Finds an executable named `name` in PATH; 0 and its path in out, or -1. */
static int find_on_path(const char *name, char *out)
{
    const char *path = getenv("PATH");
    if (!path)
        return -1;
    for (const char *p = path;;) {
        const char *colon = strchr(p, ':');
        size_t n = colon ? (size_t)(colon - p) : strlen(p);
        int len = n == 0 ? snprintf(out, PATH_SIZE, "./%s", name)
                         : snprintf(out, PATH_SIZE, "%.*s/%s", (int)n, p, name);
        struct stat st;
        if (len > 0 && len < PATH_SIZE && stat(out, &st) == 0 && S_ISREG(st.st_mode) &&
            access(out, X_OK) == 0)
            return 0;
        if (!colon)
            return -1;
        p = colon + 1;
    }
}

/* Runs argv[0] with argv, no shell; returns its exit status, or -1 when it did not run. */
static int run_program(char *const argv[])
{
    pid_t pid;
    if (posix_spawn(&pid, argv[0], NULL, NULL, argv, environ) != 0)
        return -1;
    int status;
    while (waitpid(pid, &status, 0) < 0)
        if (errno != EINTR)
            return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/* "file:" + path, so that ffmpeg takes no part of the folder's name for an option or a
 * protocol; in the frame pattern every '%' of the folder doubles. */
static int ffmpeg_path(char *out, const char *folder, const char *name, int pattern)
{
    size_t n = 0;
    const char *parts[3] = {"file:", folder, "/"};
    for (int k = 0; k < 3; k++)
        for (const char *c = parts[k]; *c; c++) {
            if (n + 2 >= PATH_SIZE)
                return -1;
            if (pattern && k == 1 && *c == '%')
                out[n++] = '%';
            out[n++] = *c;
        }
    size_t m = strlen(name);
    if (n + m >= PATH_SIZE)
        return -1;
    memcpy(out + n, name, m + 1);
    return 0;
}

/* Encodes the frames and the audio as say.mp4: H.264, or MPEG-4 part 2 if libx264 fails.
 * ffmpeg takes frame-00001.png on up to the first missing number (render() removes the frames
 * of an earlier, longer run). Not -frames:v: that stops the output before the audio is all in.
 * The pad makes odd sizes even, as yuv420p needs. Returns 0 and the codec used in *codec, or 1
 * after a message. */
static int encode_video(const char *ffmpeg, const options *o, const char **codec)
{
    char frames_in[PATH_SIZE], audio_in[PATH_SIZE], video_out[PATH_SIZE], fps[16];
    if (ffmpeg_path(frames_in, o->folder, "frame-%05d.png", 1) != 0 ||
        ffmpeg_path(audio_in, o->folder, "speech.wav", 0) != 0 ||
        ffmpeg_path(video_out, o->folder, "say.mp4", 0) != 0) {
        fprintf(stderr, "fm-say: the output folder's name is too long for ffmpeg\n");
        return 1;
    }
    snprintf(fps, sizeof fps, "%d", o->fps);
    static const char *const CODEC[2][3] = {{"libx264", "-crf", "20"}, {"mpeg4", "-q:v", "3"}};
    for (int k = 0; k < 2; k++) {
        const char *argv[] = {ffmpeg, "-nostdin", "-y", "-loglevel", "error",
                              /* the frames */
                              "-framerate", fps, "-start_number", "1", "-i", frames_in,
                              /* the audio */
                              "-i", audio_in,
                              /* the output */
                              "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", CODEC[k][0],
                              CODEC[k][1], CODEC[k][2], "-pix_fmt", "yuv420p", "-c:a", "aac",
                              video_out, NULL};
        int status = run_program((char *const *)argv);
        if (status == 0) {
            *codec = CODEC[k][0];
            return 0;
        }
        if (status < 0) {
            fprintf(stderr, "fm-say: could not run %s\n", ffmpeg);
            break;
        }
        fprintf(stderr, "fm-say: ffmpeg -c:v %s failed (exit status %d)%s\n", CODEC[k][0], status,
                k == 0 ? "; trying mpeg4" : "");
    }
    return 1;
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
    memset(&c, 0, sizeof c);
    memset(&view, 0, sizeof view);
    unsigned char palette[768];
    canvas_palette(palette);
    fm_face_info info = {.struct_size = sizeof info};
    fm_rig_info rig = {.struct_size = sizeof rig};
    fm_rig_report report = {.struct_size = sizeof report};
    fm_face_get_info(face, &info);
    fm_rig_get_info(info.rig, &rig);
    fm_rig_get_report(info.rig, &report);
    float *positions = malloc((size_t)info.vertex_count * 3 * sizeof(float));
    int status = 0;
    if (!positions || face_view_init(&view, rig.mesh, o->width, o->height) != 0 ||
        (report.scale > 0.0f &&
         face_view_set_axes(&view, report.left, report.up, report.forward) != 0) ||
        canvas_init(&c, o->width, o->height) != 0) {
        fprintf(stderr, "fm-say: cannot allocate a %dx%d frame\n", o->width, o->height);
        status = 1;
    }
    char path[PATH_SIZE], name[32];
    for (int i = 0; i < frames && status == 0; i++) {
        double t0 = now_seconds();
        fm_error err;
        fm_result r = fm_face_set_track(face, track, (double)i / o->fps, &err);
        if (r != FM_OK || (r = fm_face_evaluate(face, positions, 12)) != FM_OK) {
            fprintf(stderr, "fm-say: frame %d: %s\n", i + 1,
                    err.message[0] ? err.message : fm_result_string(r));
            status = 1;
            break;
        }
        double t1 = now_seconds();
        face_view_draw(&view, &c, positions);
        double t2 = now_seconds();
        snprintf(name, sizeof name, "frame-%05d.png", i + 1);
        if (join_path(path, o->folder, name) != 0) {
            status = 1;
        } else if (png_write(path, &c, palette) != 0) {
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
        if (join_path(path, o->folder, name) != 0 || remove(path) != 0)
            break;
    }
    canvas_free(&c);
    face_view_free(&view);
    free(positions);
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
    if ((status = synthesize(&o, &s)) != 0)
        goto done;
    tm.synthesis = now_seconds() - t0;
    double duration = fmax((double)s.sample_count / s.rate, s.end_time);
    status = 1;
    if (join_path(path, o.folder, "speech.wav") != 0 || write_wav(path, &s) != 0)
        goto done;
    printf("wrote %s (%.3f s, %d Hz, 16-bit mono)\n", path, duration, s.rate);

    uint32_t read_back = 0;
    if (build_track(&s, duration, track, &sg) != 0 ||
        join_path(path, o.folder, "phonemes.tsv") != 0 || write_tsv(path, &o, &sg) != 0 ||
        check_tsv(path, visemes, &sg, &read_back) != 0)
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
    if (o.video && find_on_path("ffmpeg", ffmpeg) != 0) {
        video = "not made (no ffmpeg on PATH)";
    } else if (o.video) {
        const char *codec = NULL;
        t0 = now_seconds();
        if (encode_video(ffmpeg, &o, &codec) != 0 || join_path(path, o.folder, "say.mp4") != 0)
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
