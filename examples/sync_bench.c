/* fm-sync-bench: lip sync from recorded speech measured against the truth (issue 15).
 *
 * espeak-ng speaks the sentences of sync_sentences.h, reporting each phoneme's exact time: that
 * is the truth. The audio goes through the library's WAV reader to PocketSphinx's rate, and the
 * listener (listen.h) hears it twice, aligning the transcript and recognising freely. Printed
 * for each voice and each way of listening: phoneme onset error, bilabials found, viseme
 * agreement over time, the lip gap of the default face at the true bilabial centres, and the
 * time taken. `--check-metrics` runs the metrics on the truth against itself and against a
 * shifted copy instead, where the answers are known. */
#define _POSIX_C_SOURCE 200809L

#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <sys/wait.h>
#include <unistd.h>

#include "listen.h"
#include "speak.h"
#include "sync_sentences.h"

#define PROGRAM "fm-sync-bench"

#define SAMPLE_STEP 0.010     /* s: viseme agreement is sampled this often */
#define NEAREST_WINDOW 0.100  /* s: without a transcript, the farthest onset that still pairs */
#define BILABIAL_SLACK 0.050  /* s: a recognised bilabial this close to the true centre counts */
#define CLOSED_GAP 0.01       /* eye distances: lips nearer than this are closed */
#define CHECK_SHIFT 0.020     /* s: the shifted copy of --check-metrics */
#define TARGET_CLOSED 0.90    /* issue 15, with a transcript: bilabial centres closed */
#define TARGET_ONSET 0.030    /* s: issue 15, with a transcript: median onset error below */

/* The voices, each with a rate (0: the voice's own, 175 words a minute). */
typedef struct voice_setting {
    const char *voice;
    int rate;
    const char *label;
} voice_setting;

static const voice_setting VOICES[] = {
    {"en-us", 0, "en-us at the default rate (175 wpm)"},
    {"en", 200, "en at 200 wpm"},
};
#define VOICE_COUNT (sizeof VOICES / sizeof VOICES[0])

enum { MODE_ALIGN, MODE_RECOGNISE, MODE_COUNT };
static const char *const MODE_LABEL[MODE_COUNT] = {"with transcript", "without transcript"};

/* ---------------------------------------------------------------------------------------------
 * Timed phonemes and growing lists. */

typedef struct phone {
    double start, end;
    uint32_t phoneme;
} phone;

typedef struct phones {
    phone *items;
    size_t count, capacity;
} phones;

typedef struct values {
    double *items;
    size_t count, capacity;
} values;

static int grow(void **items, size_t *capacity, size_t need, size_t size)
{
    if (need <= *capacity)
        return 0;
    size_t c = *capacity ? *capacity : 64;
    while (c < need)
        c *= 2;
    void *p = c <= SIZE_MAX / size ? realloc(*items, c * size) : NULL;
    if (!p) {
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
        return 1;
    }
    *items = p;
    *capacity = c;
    return 0;
}

static int phones_add(phones *p, double start, double end, uint32_t phoneme)
{
    if (grow((void **)&p->items, &p->capacity, p->count + 1, sizeof(phone)))
        return 1;
    p->items[p->count++] = (phone){start, end, phoneme};
    return 0;
}

static int values_add(values *v, double x)
{
    if (grow((void **)&v->items, &v->capacity, v->count + 1, sizeof(double)))
        return 1;
    v->items[v->count++] = x;
    return 0;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The median (the mean of the middle two for an even count), NAN when empty. Sorts v. */
static double median(values *v)
{
    if (v->count == 0)
        return NAN;
    qsort(v->items, v->count, sizeof(double), compare_doubles);
    size_t h = v->count / 2;
    return v->count % 2 ? v->items[h] : 0.5 * (v->items[h - 1] + v->items[h]);
}

/* The 90th percentile by nearest rank: the smallest value with at least 90% of them at or
 * below it. NAN when empty. Sorts v. */
static double percentile90(values *v)
{
    if (v->count == 0)
        return NAN;
    qsort(v->items, v->count, sizeof(double), compare_doubles);
    size_t rank = (9 * v->count + 9) / 10; /* ceil(0.9 n) */
    return v->items[rank - 1];
}

static double share(size_t part, size_t whole)
{
    return whole ? 100.0 * (double)part / (double)whole : NAN;
}

/* The phoneme spoken at t: that of the phone whose span holds it, else silence. */
static uint32_t phoneme_at(const phones *p, double t)
{
    for (size_t i = 0; i < p->count; i++)
        if (p->items[i].start <= t && t < p->items[i].end)
            return p->items[i].phoneme;
    return FM_PHONEME_SIL;
}

/* The phones other than silence, in order (the listener returns no silence; espeak-ng's truth
 * has pauses). */
static int speech_only(const phones *in, phones *out)
{
    out->count = 0;
    for (size_t i = 0; i < in->count; i++)
        if (in->items[i].phoneme != FM_PHONEME_SIL &&
            phones_add(out, in->items[i].start, in->items[i].end, in->items[i].phoneme))
            return 1;
    return 0;
}

/* ---------------------------------------------------------------------------------------------
 * The face, to see whether the lips shut: the default face, its lip landmarks and eye
 * distance, and a track over its visemes to drive it. */

typedef struct lips {
    fm_face *face;
    fm_track *track;
    float *positions;
    uint32_t upper, lower; /* lip_upper_mid, lip_lower_mid */
    float up[3];           /* the face frame's up */
    double eye_distance;
    double rest_gap; /* over the eye distance */
} lips;

static void lips_close(lips *l)
{
    fm_track_destroy(l->track);
    fm_face_destroy(l->face);
    free(l->positions);
    memset(l, 0, sizeof *l);
}

static int lips_open(lips *l)
{
    memset(l, 0, sizeof *l);
    fm_error err;
    if (fm_face_create(NULL, &l->face, &err) != FM_OK) {
        fprintf(stderr, "%s: the default face: %s\n", PROGRAM, err.message);
        return 1;
    }
    fm_face_info info = {.struct_size = sizeof info};
    fm_rig_report report = {.struct_size = sizeof report};
    fm_face_get_info(l->face, &info);
    fm_rig_get_report(info.rig, &report);
    if (fm_track_create(info.phonemes, NULL, &l->track, &err) != FM_OK) {
        fprintf(stderr, "%s: %s\n", PROGRAM, err.message);
        lips_close(l);
        return 1;
    }
    if (fm_mesh_find_landmark(info.mesh, "lip_upper_mid", &l->upper) != FM_OK ||
        fm_mesh_find_landmark(info.mesh, "lip_lower_mid", &l->lower) != FM_OK ||
        !(report.scale > 0.0f)) {
        fprintf(stderr, "%s: the default face lacks its lip landmarks or eye distance\n",
                PROGRAM);
        lips_close(l);
        return 1;
    }
    l->positions = malloc((size_t)info.vertex_count * 3 * sizeof(float));
    if (!l->positions) {
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
        lips_close(l);
        return 1;
    }
    memcpy(l->up, report.up, sizeof l->up);
    l->eye_distance = report.scale;
    l->rest_gap = report.lip_rest_gap;
    return 0;
}

/* Puts the phones on the track, in order: a start before the previous end is moved to it and
 * a phone left empty is dropped (the track takes neither). */
static int lips_set_phones(lips *l, const phones *p)
{
    fm_track_clear(l->track);
    double previous_end = -1e9;
    for (size_t i = 0; i < p->count; i++) {
        double start = fmax(p->items[i].start, previous_end), end = p->items[i].end;
        if (!(end > start))
            continue;
        fm_error err;
        if (fm_track_add_phoneme(l->track, start, end, p->items[i].phoneme, 1.0f, &err) !=
            FM_OK) {
            fprintf(stderr, "%s: %s\n", PROGRAM, err.message);
            return 1;
        }
        previous_end = end;
    }
    return 0;
}

/* The gap between the lip mids at time t on the track, along the face's up axis, over the eye
 * distance: 0 or below when the lips touch (below: pressed together). */
static int lips_gap(lips *l, double t, double *out)
{
    fm_error err;
    if (fm_face_set_track(l->face, l->track, t, &err) != FM_OK) {
        fprintf(stderr, "%s: %s\n", PROGRAM, err.message);
        return 1;
    }
    fm_face_evaluate(l->face, l->positions, 12);
    const float *a = l->positions + 3 * l->upper, *b = l->positions + 3 * l->lower;
    double gap = 0.0;
    for (int k = 0; k < 3; k++)
        gap += (double)(a[k] - b[k]) * l->up[k];
    *out = gap / l->eye_distance;
    return 0;
}

/* ---------------------------------------------------------------------------------------------
 * The metrics, summed over the sentences of one condition (a voice, a way of listening). */

typedef struct tally {
    values onset;             /* |recognised onset - true onset| of paired phonemes, s */
    size_t truth_phonemes;    /* true phonemes other than silence */
    size_t paired, same;      /* paired with a recognised one; of those, the same phoneme */
    size_t bilabials, found;  /* true bilabials; with a recognised bilabial near the centre */
    size_t samples, agree;    /* 10 ms samples; with the same viseme */
    values gap_heard, gap_true; /* lip gaps at the true bilabial centres, eye distances */
    size_t closed_heard, closed_true;
    size_t closed_at_rest;    /* closed under the recognised track with no phoneme there */
    size_t sentences, failures; /* sentences; those the listener failed on */
    double audio_seconds, listen_seconds;
} tally;

static void tally_free(tally *t)
{
    free(t->onset.items);
    free(t->gap_heard.items);
    free(t->gap_true.items);
    memset(t, 0, sizeof *t);
}

/* With a transcript the recognised phonemes are the transcript's, in order, so they pair with
 * the true ones by a monotonic alignment: the edit distance between the two phoneme sequences
 * (a substitution costs 1 unless the phonemes are equal, an insertion or deletion 1), and each
 * pair on the diagonal of the cheapest path, equal or substituted, is paired. */
static int pair_in_order(const phones *truth, const phones *heard, tally *t)
{
    size_t n = truth->count, m = heard->count, w = m + 1;
    unsigned *cost = malloc((n + 1) * w * sizeof(unsigned));
    if (!cost) {
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
        return 1;
    }
    for (size_t i = 0; i <= n; i++)
        cost[i * w] = (unsigned)i;
    for (size_t j = 0; j <= m; j++)
        cost[j] = (unsigned)j;
    for (size_t i = 1; i <= n; i++)
        for (size_t j = 1; j <= m; j++) {
            unsigned diagonal = cost[(i - 1) * w + j - 1] +
                                (truth->items[i - 1].phoneme != heard->items[j - 1].phoneme);
            unsigned up = cost[(i - 1) * w + j] + 1, left = cost[i * w + j - 1] + 1;
            unsigned best = diagonal;
            best = up < best ? up : best;
            cost[i * w + j] = left < best ? left : best;
        }
    /* Back from the end, preferring the diagonal, so ties resolve the same way every run. */
    int status = 0;
    for (size_t i = n, j = m; status == 0 && i > 0 && j > 0;) {
        unsigned here = cost[i * w + j];
        int equal = truth->items[i - 1].phoneme == heard->items[j - 1].phoneme;
        if (here == cost[(i - 1) * w + j - 1] + !equal) {
            t->paired++;
            t->same += (size_t)equal;
            status = values_add(&t->onset, fabs(heard->items[j - 1].start -
                                                truth->items[i - 1].start));
            i--, j--;
        } else if (here == cost[(i - 1) * w + j] + 1) {
            i--;
        } else {
            j--;
        }
    }
    free(cost);
    return status;
}

/* Without a transcript: each true phoneme pairs with the recognised one of the same viseme
 * whose onset is nearest, when within NEAREST_WINDOW (the earlier one on a tie). */
static int pair_nearest(const phones *truth, const phones *heard, tally *t)
{
    for (size_t i = 0; i < truth->count; i++) {
        const phone *p = &truth->items[i];
        double best = INFINITY;
        int same = 0;
        for (size_t j = 0; j < heard->count; j++) {
            const phone *q = &heard->items[j];
            double d = fabs(q->start - p->start);
            if (fm_phoneme_viseme(q->phoneme) == fm_phoneme_viseme(p->phoneme) && d < best) {
                best = d;
                same = q->phoneme == p->phoneme;
            }
        }
        if (best <= NEAREST_WINDOW) {
            t->paired++;
            t->same += (size_t)same;
            if (values_add(&t->onset, best))
                return 1;
        }
    }
    return 0;
}

static int is_bilabial(uint32_t phoneme)
{
    uint32_t pp = 0;
    fm_viseme_find("PP", &pp, NULL);
    return fm_phoneme_viseme(phoneme) == pp;
}

/* Adds one sentence to the tally. truth: espeak-ng's segments (silence included, as the true
 * track has them); heard: the listener's phonemes; duration: of the audio, s. */
static int measure(const phones *truth, const phones *heard, double duration, int in_order,
                   lips *l, tally *t)
{
    phones spoken = {0}, recognised = {0};
    int status = speech_only(truth, &spoken) || speech_only(heard, &recognised);
    if (status == 0) {
        t->truth_phonemes += spoken.count;
        status = in_order ? pair_in_order(&spoken, &recognised, t)
                          : pair_nearest(&spoken, &recognised, t);
    }
    /* Bilabials found: a recognised bilabial whose span, widened by BILABIAL_SLACK each side,
     * holds the true one's centre. */
    for (size_t i = 0; status == 0 && i < spoken.count; i++) {
        const phone *p = &spoken.items[i];
        if (!is_bilabial(p->phoneme))
            continue;
        double centre = 0.5 * (p->start + p->end);
        int found = 0;
        for (size_t j = 0; j < recognised.count; j++) {
            const phone *q = &recognised.items[j];
            found |= is_bilabial(q->phoneme) && q->start - BILABIAL_SLACK <= centre &&
                     centre <= q->end + BILABIAL_SLACK;
        }
        t->bilabials++;
        t->found += (size_t)found;
    }
    /* Viseme agreement, silence (no phone) being the rest viseme on either side. */
    for (size_t k = 0; status == 0 && k * SAMPLE_STEP < duration; k++) {
        double time = k * SAMPLE_STEP;
        t->samples++;
        t->agree += fm_phoneme_viseme(phoneme_at(truth, time)) ==
                    fm_phoneme_viseme(phoneme_at(heard, time));
    }
    /* The lip gap at each true bilabial centre, the face driven by the recognised track, then
     * by the true one. */
    for (int which = 0; which < 2 && status == 0; which++) {
        status = lips_set_phones(l, which == 0 ? heard : truth);
        for (size_t i = 0; status == 0 && i < spoken.count; i++) {
            const phone *p = &spoken.items[i];
            double gap = 0.0;
            if (!is_bilabial(p->phoneme))
                continue;
            status = lips_gap(l, 0.5 * (p->start + p->end), &gap) ||
                     values_add(which == 0 ? &t->gap_heard : &t->gap_true, gap);
            if (status)
                break;
            if (which == 0) {
                t->closed_heard += gap < CLOSED_GAP;
                t->closed_at_rest += gap < CLOSED_GAP &&
                                     phoneme_at(heard, 0.5 * (p->start + p->end)) ==
                                         FM_PHONEME_SIL;
            } else
                t->closed_true += gap < CLOSED_GAP;
        }
    }
    t->audio_seconds += duration;
    t->sentences++;
    free(spoken.items);
    free(recognised.items);
    return status;
}

/* What the targets are judged on. */
typedef struct outcome {
    double onset;          /* median onset error, s */
    double closed;         /* share of true bilabial centres closed by the recognised track */
    double closed_talking; /* the same with a recognised phoneme there (not at rest) */
} outcome;

/* Prints the tally's figures (and times unless timing is 0) into *out. */
static void report(const char *title, tally *t, int timing, outcome *out)
{
    double onset_median = median(&t->onset), onset_p90 = percentile90(&t->onset);
    printf("%s:\n", title);
    if (t->failures)
        printf("  the listener failed on %zu of %zu sentences (counted as nothing heard)\n",
               t->failures, t->sentences);
    printf("  onset error: median %.1f ms, 90th percentile %.1f ms; %zu of %zu true phonemes "
           "paired (%.1f%%), %.1f%% of those the same phoneme, %.1f%% missing\n",
           1000.0 * onset_median, 1000.0 * onset_p90, t->paired, t->truth_phonemes,
           share(t->paired, t->truth_phonemes), share(t->same, t->paired),
           share(t->truth_phonemes - t->paired, t->truth_phonemes));
    printf("  bilabials with a recognised bilabial within 50 ms of their centre: %.1f%% "
           "(%zu of %zu)\n",
           share(t->found, t->bilabials), t->found, t->bilabials);
    printf("  viseme agreement every 10 ms: %.1f%% of %zu samples\n", share(t->agree, t->samples),
           t->samples);
    /* Rounded so that a gap of -0.00001 (lips pressed) does not print as "-0.0000". */
    double heard = round(1e4 * median(&t->gap_heard)) / 1e4 + 0.0;
    double truth = round(1e4 * median(&t->gap_true)) / 1e4 + 0.0;
    printf("  lip gap at the true bilabial centres (eye distances): recognised track median "
           "%.4f, %.1f%% closed (%zu of %zu; %zu of them at rest, no phoneme heard there); "
           "true track median %.4f, %.1f%% closed\n",
           heard, share(t->closed_heard, t->gap_heard.count), t->closed_heard,
           t->gap_heard.count, t->closed_at_rest, truth,
           share(t->closed_true, t->gap_true.count));
    if (timing)
        printf("  time: %.3f s of listening per second of audio (%.1f s for %.1f s)\n",
               t->audio_seconds > 0 ? t->listen_seconds / t->audio_seconds : 0.0,
               t->listen_seconds, t->audio_seconds);
    size_t n = t->gap_heard.count ? t->gap_heard.count : 1;
    out->onset = onset_median;
    out->closed = (double)t->closed_heard / n;
    out->closed_talking = (double)(t->closed_heard - t->closed_at_rest) / n;
}

/* ---------------------------------------------------------------------------------------------
 * The truth: espeak-ng's speech of each sentence, its segments, and its audio at LISTEN_RATE
 * read back through fm_audio_parse (a WAV made in memory), as fm-sync reads a file. */

typedef struct utterance {
    phones truth;
    float *samples; /* at LISTEN_RATE */
    size_t sample_count;
    double duration; /* s, of the synthesised audio */
} utterance;

static void utterance_free(utterance *u)
{
    free(u->truth.items);
    free(u->samples);
    memset(u, 0, sizeof *u);
}

static void put_le(unsigned char *p, uint32_t v, int bytes)
{
    for (int i = 0; i < bytes; i++)
        p[i] = (unsigned char)((v >> (8 * i)) & 0xff);
}

/* The speech as a RIFF/WAVE file in memory (PCM, 16-bit, mono), read back at LISTEN_RATE. */
static int resample(const speech *s, const char *name, utterance *u)
{
    if (s->sample_count > (UINT32_MAX - 44) / 2) {
        fprintf(stderr, "%s: %s: too long for a WAV\n", PROGRAM, name);
        return 1;
    }
    size_t size = 44 + 2 * s->sample_count;
    unsigned char *wav = malloc(size);
    if (!wav) {
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
        return 1;
    }
    memcpy(wav, "RIFF", 4);
    put_le(wav + 4, (uint32_t)(size - 8), 4);
    memcpy(wav + 8, "WAVEfmt ", 8);
    put_le(wav + 16, 16, 4);
    put_le(wav + 20, 1, 2); /* PCM */
    put_le(wav + 22, 1, 2); /* mono */
    put_le(wav + 24, (uint32_t)s->rate, 4);
    put_le(wav + 28, (uint32_t)s->rate * 2, 4);
    put_le(wav + 32, 2, 2);
    put_le(wav + 34, 16, 2);
    memcpy(wav + 36, "data", 4);
    put_le(wav + 40, (uint32_t)(2 * s->sample_count), 4);
    for (size_t i = 0; i < s->sample_count; i++)
        put_le(wav + 44 + 2 * i, (uint16_t)s->samples[i], 2);

    fm_audio_desc desc;
    fm_audio_desc_default(&desc);
    desc.sample_rate = LISTEN_RATE;
    fm_audio *audio = NULL;
    fm_error err;
    fm_audio_info info = {.struct_size = sizeof info};
    int status = 0;
    if (fm_audio_parse(wav, size, name, &desc, &audio, &err) != FM_OK) {
        fprintf(stderr, "%s: %s\n", PROGRAM, err.message);
        status = 1;
    } else if (fm_audio_get_info(audio, &info) != FM_OK || info.sample_rate != LISTEN_RATE) {
        fprintf(stderr, "%s: %s: fm_audio_parse gave the wrong rate\n", PROGRAM, name);
        status = 1;
    } else {
        u->samples = malloc((info.sample_count ? info.sample_count : 1) * sizeof(float));
        if (!u->samples) {
            fprintf(stderr, "%s: out of memory\n", PROGRAM);
            status = 1;
        } else {
            memcpy(u->samples, info.samples, info.sample_count * sizeof(float));
            u->sample_count = info.sample_count;
        }
    }
    fm_audio_destroy(audio);
    free(wav);
    return status;
}

/* espeak-ng cannot be started twice in one process (this version hangs in its second
 * espeak_Initialize / espeak_Terminate, while fm-say and the tool speak once), so each
 * sentence is spoken in a child process, which sends the speech back through a pipe. */
typedef struct speech_header {
    int rate;
    size_t sample_count, event_count, exact_times;
    double end_time;
} speech_header;

static int write_all(int fd, const void *data, size_t size)
{
    const char *p = data;
    while (size > 0) {
        ssize_t n = write(fd, p, size);
        if (n <= 0)
            return 1;
        p += n, size -= (size_t)n;
    }
    return 0;
}

static int read_all(int fd, void *data, size_t size)
{
    char *p = data;
    while (size > 0) {
        ssize_t n = read(fd, p, size);
        if (n <= 0)
            return 1;
        p += n, size -= (size_t)n;
    }
    return 0;
}

static int speak_in_child(const voice_setting *v, const char *text, speech *s)
{
    memset(s, 0, sizeof *s);
    int fd[2];
    if (pipe(fd) != 0) {
        fprintf(stderr, "%s: cannot make a pipe for espeak-ng\n", PROGRAM);
        return 1;
    }
    fflush(stdout);
    fflush(stderr);
    pid_t child = fork();
    if (child < 0) {
        fprintf(stderr, "%s: cannot start a process for espeak-ng\n", PROGRAM);
        close(fd[0]);
        close(fd[1]);
        return 1;
    }
    if (child == 0) {
        close(fd[0]);
        speech c;
        int status = speak_synthesize(PROGRAM, v->voice, v->rate, text, &c);
        speech_header h = {c.rate, c.sample_count, c.event_count, c.exact_times, c.end_time};
        if (status == 0 && (write_all(fd[1], &h, sizeof h) ||
                            write_all(fd[1], c.samples, c.sample_count * sizeof(short)) ||
                            write_all(fd[1], c.events, c.event_count * sizeof(phoneme_event))))
            status = 1;
        speech_free(&c);
        close(fd[1]);
        _exit(status);
    }
    close(fd[1]);
    speech_header h;
    int status = read_all(fd[0], &h, sizeof h);
    if (status == 0) {
        s->samples = malloc((h.sample_count ? h.sample_count : 1) * sizeof(short));
        s->events = malloc((h.event_count ? h.event_count : 1) * sizeof(phoneme_event));
        status = !s->samples || !s->events ||
                 read_all(fd[0], s->samples, h.sample_count * sizeof(short)) ||
                 read_all(fd[0], s->events, h.event_count * sizeof(phoneme_event));
        s->rate = h.rate;
        s->sample_count = s->sample_capacity = h.sample_count;
        s->event_count = s->event_capacity = h.event_count;
        s->exact_times = h.exact_times;
        s->end_time = h.end_time;
    }
    close(fd[0]);
    /* The speech read whole is the success; only without it does the child's status say why
     * (it printed the reason), so a child that fails after sending counts as done. */
    int wstatus = 0;
    int waited = waitpid(child, &wstatus, 0) == child;
    if (status && waited && WIFEXITED(wstatus) && WEXITSTATUS(wstatus) != 0)
        return WEXITSTATUS(wstatus);
    if (status)
        fprintf(stderr, "%s: the speech did not come back from espeak-ng's process\n", PROGRAM);
    return status;
}

/* Speaks sentence `index` with the voice into *u, counting its phonemes into covered[]. */
static int make_truth(const voice_setting *v, size_t index, int with_audio, lips *l,
                      size_t covered[FM_PHONEME_COUNT], utterance *u)
{
    memset(u, 0, sizeof *u);
    speech s;
    segments sg = {0};
    char name[64];
    snprintf(name, sizeof name, "%s sentence %zu", v->voice, index + 1);
    int status = speak_in_child(v, SYNC_SENTENCES[index], &s) != 0;
    if (status == 0) {
        u->duration = (double)s.sample_count / s.rate;
        fm_track_clear(l->track);
        status = speak_build_track(PROGRAM, &s, u->duration, l->track, &sg);
    }
    if (status == 0 && (sg.unmapped || sg.refused)) {
        fprintf(stderr, "%s: %s: %zu phonemes unmapped, %zu refused by the track\n", PROGRAM,
                name, sg.unmapped, sg.refused);
        status = 1;
    }
    for (size_t i = 0; status == 0 && i < sg.count; i++) {
        covered[sg.items[i].phoneme]++;
        status = phones_add(&u->truth, sg.items[i].start, sg.items[i].end, sg.items[i].phoneme);
    }
    if (status == 0 && with_audio)
        status = resample(&s, name, u);
    free(sg.items);
    speech_free(&s);
    if (status)
        utterance_free(u);
    return status;
}

/* Prints the phonemes the voice's sentences hold, with counts; 1 when one is missing. */
static int report_coverage(const voice_setting *v, const size_t covered[FM_PHONEME_COUNT])
{
    size_t have = 0;
    for (uint32_t p = 0; p < FM_PHONEME_COUNT; p++)
        have += covered[p] > 0;
    printf("%s: %zu of %u phonemes covered:", v->label, have, FM_PHONEME_COUNT);
    for (uint32_t p = 0; p < FM_PHONEME_COUNT; p++) {
        if (p % 10 == 0)
            printf("\n ");
        printf(" %s %zu", fm_phoneme_name(p), covered[p]);
    }
    printf("\n");
    if (have == FM_PHONEME_COUNT)
        return 0;
    fprintf(stderr, "%s: the sentences miss phonemes for %s:", PROGRAM, v->label);
    for (uint32_t p = 0; p < FM_PHONEME_COUNT; p++)
        if (!covered[p])
            fprintf(stderr, " %s", fm_phoneme_name(p));
    fprintf(stderr, "\n");
    return 1;
}

static double seconds_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* ---------------------------------------------------------------------------------------------
 * The benchmark: every voice, every sentence, both ways of listening. */

static int copy_heard(const listen_phones *in, phones *out)
{
    out->count = 0;
    for (size_t i = 0; i < in->count; i++)
        if (phones_add(out, in->items[i].start, in->items[i].end, in->items[i].phoneme))
            return 1;
    return 0;
}

/* Speaks every sentence with the voice into u[] (SYNC_SENTENCE_COUNT of them, zeroed) and
 * prints the phonemes covered: 0, or 1 after a message (also when a phoneme is missing). */
static int speak_all(const voice_setting *v, int with_audio, lips *l, utterance *u)
{
    size_t covered[FM_PHONEME_COUNT] = {0};
    for (size_t i = 0; i < SYNC_SENTENCE_COUNT; i++)
        if (make_truth(v, i, with_audio, l, covered, &u[i]))
            return 1;
    return report_coverage(v, covered);
}

static void free_all(utterance *u)
{
    for (size_t i = 0; u && i < SYNC_SENTENCE_COUNT; i++)
        utterance_free(&u[i]);
    free(u);
}

static int run_voice(const voice_setting *v, listener *ear, lips *l, int timing,
                     outcome out[MODE_COUNT])
{
    tally t[MODE_COUNT];
    memset(t, 0, sizeof t);
    phones heard = {0};
    listen_phones got = {0};
    utterance *u = calloc(SYNC_SENTENCE_COUNT, sizeof *u);
    int status = u ? speak_all(v, 1, l, u) : 1;
    if (!u)
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
    for (size_t i = 0; status == 0 && i < SYNC_SENTENCE_COUNT; i++)
        for (int mode = 0; status == 0 && mode < MODE_COUNT; mode++) {
            double begin = seconds_now();
            status = mode == MODE_ALIGN
                         ? listen_align(ear, u[i].samples, u[i].sample_count, SYNC_SENTENCES[i],
                                        &got, NULL)
                         : listen_recognise(ear, u[i].samples, u[i].sample_count, &got);
            t[mode].listen_seconds += seconds_now() - begin;
            /* A sentence the listener fails on is a result too: nothing heard. */
            if (status) {
                fprintf(stderr, "%s: %s sentence %zu (\"%s\"), %s: the listener failed\n",
                        PROGRAM, v->voice, i + 1, SYNC_SENTENCES[i], MODE_LABEL[mode]);
                t[mode].failures++;
                got.count = 0;
            }
            status = copy_heard(&got, &heard) ||
                     measure(&u[i].truth, &heard, u[i].duration, mode == MODE_ALIGN, l,
                             &t[mode]);
        }
    for (int mode = 0; status == 0 && mode < MODE_COUNT; mode++) {
        char title[128];
        snprintf(title, sizeof title, "%s, %s (%zu sentences)", v->label, MODE_LABEL[mode],
                 SYNC_SENTENCE_COUNT);
        report(title, &t[mode], timing, &out[mode]);
    }
    for (int mode = 0; mode < MODE_COUNT; mode++)
        tally_free(&t[mode]);
    free(heard.items);
    listen_phones_free(&got);
    free_all(u);
    return status;
}

static int run_bench(int timing)
{
    lips l;
    if (lips_open(&l))
        return 1;
    listen_options options = {NULL, NULL, NULL, 1};
    double begin = seconds_now();
    listener *ear = listen_create(PROGRAM, &options);
    if (!ear) {
        lips_close(&l);
        return 1;
    }
    printf("%s: espeak-ng's phoneme events are the truth; the listener hears its audio read by "
           "fm_audio_parse at %d Hz\n",
           PROGRAM, LISTEN_RATE);
    printf("face: the default face; lip gap at rest %.4f eye distances, closed below %.2f\n",
           l.rest_gap, CLOSED_GAP);
    if (timing)
        printf("listener set up in %.2f s\n", seconds_now() - begin);
    outcome out[VOICE_COUNT][MODE_COUNT];
    int status = 0;
    for (size_t v = 0; status == 0 && v < VOICE_COUNT; v++)
        status = run_voice(&VOICES[v], ear, &l, timing, out[v]);
    if (status == 0) {
        printf("targets with a transcript (issue 15): 90%% of bilabial centres closed, median "
               "onset error under 30 ms\n");
        for (size_t v = 0; v < VOICE_COUNT; v++) {
            const outcome *o = &out[v][MODE_ALIGN];
            printf("  %s: closed %.1f%%, %.1f%% under a heard phoneme (the rest pose is "
                   "closed): %s; median onset error %.1f ms: %s\n",
                   VOICES[v].label, 100.0 * o->closed, 100.0 * o->closed_talking,
                   o->closed >= TARGET_CLOSED ? "met" : "NOT met", 1000.0 * o->onset,
                   o->onset < TARGET_ONSET ? "met" : "NOT met");
        }
    }
    listen_destroy(ear);
    lips_close(&l);
    return status;
}

/* ---------------------------------------------------------------------------------------------
 * --check-metrics: the metrics where the answer is known. Against itself the truth must score
 * perfectly; against a copy CHECK_SHIFT later, every onset pairs (in order) CHECK_SHIFT away,
 * every bilabial is still found (the shift is within BILABIAL_SLACK), and agreement drops. */

static int expect(int ok, const char *what)
{
    printf("  %s: %s\n", ok ? "ok" : "FAILED", what);
    return !ok;
}

/* Checks one tally of the truth against a copy (shifted: 0 itself, 1 CHECK_SHIFT later);
 * returns 1 when a known answer is not met. */
static int check_tally(tally *x, int shifted, int mode)
{
    double onset = median(&x->onset), p90 = percentile90(&x->onset);
    int failed = 0;
    if (!shifted) {
        failed |= expect(x->paired == x->truth_phonemes && x->same == x->paired,
                         "every phoneme pairs with itself");
        failed |= expect(onset == 0.0 && p90 == 0.0, "onset error 0");
        failed |= expect(x->found == x->bilabials && x->bilabials > 0, "every bilabial found");
        failed |= expect(x->agree == x->samples, "viseme agreement 100%");
        failed |= expect(x->closed_heard == x->closed_true &&
                             memcmp(x->gap_heard.items, x->gap_true.items,
                                    x->gap_true.count * sizeof(double)) == 0,
                         "the lip gaps equal the true track's");
        return failed;
    }
    if (mode == MODE_ALIGN) {
        failed |= expect(x->paired == x->truth_phonemes && x->same == x->paired,
                         "every phoneme pairs with its shifted copy");
        failed |= expect(fabs(onset - CHECK_SHIFT) < 1e-9 && fabs(p90 - CHECK_SHIFT) < 1e-9,
                         "median and 90th percentile onset error 20 ms (to 1e-9 s)");
    } else {
        /* A nearer phoneme of the same viseme may pair instead of the copy, never a farther
         * one. */
        failed |= expect(x->paired == x->truth_phonemes && p90 <= CHECK_SHIFT + 1e-9,
                         "every phoneme pairs, none farther than 20 ms");
    }
    failed |= expect(x->found == x->bilabials, "every bilabial still found");
    failed |= expect(x->agree < x->samples, "viseme agreement below 100%");
    return failed;
}

static int check_voice(const voice_setting *v, lips *l)
{
    tally t[2][MODE_COUNT]; /* [0]: against itself, [1]: shifted */
    memset(t, 0, sizeof t);
    phones shifted = {0};
    utterance *u = calloc(SYNC_SENTENCE_COUNT, sizeof *u);
    int status = u ? speak_all(v, 0, l, u) : 1;
    if (!u)
        fprintf(stderr, "%s: out of memory\n", PROGRAM);
    for (size_t i = 0; status == 0 && i < SYNC_SENTENCE_COUNT; i++) {
        shifted.count = 0;
        for (size_t k = 0; status == 0 && k < u[i].truth.count; k++) {
            const phone *p = &u[i].truth.items[k];
            if (p->phoneme != FM_PHONEME_SIL)
                status = phones_add(&shifted, p->start + CHECK_SHIFT, p->end + CHECK_SHIFT,
                                    p->phoneme);
        }
        for (int mode = 0; status == 0 && mode < MODE_COUNT; mode++)
            status = measure(&u[i].truth, &u[i].truth, u[i].duration, mode == MODE_ALIGN, l,
                             &t[0][mode]) ||
                     measure(&u[i].truth, &shifted, u[i].duration, mode == MODE_ALIGN, l,
                             &t[1][mode]);
    }
    int failed = status;
    for (int copy = 0; status == 0 && copy < 2; copy++)
        for (int mode = 0; mode < MODE_COUNT; mode++) {
            char title[160];
            snprintf(title, sizeof title, "the truth (%s) against %s, %s", v->label,
                     copy ? "itself 20 ms later" : "itself", MODE_LABEL[mode]);
            outcome o;
            report(title, &t[copy][mode], 0, &o);
            failed |= check_tally(&t[copy][mode], copy, mode);
        }
    for (int copy = 0; copy < 2; copy++)
        for (int mode = 0; mode < MODE_COUNT; mode++)
            tally_free(&t[copy][mode]);
    free(shifted.items);
    free_all(u);
    return failed;
}

static int check_metrics(void)
{
    lips l;
    if (lips_open(&l))
        return 1;
    printf("face: the default face; lip gap at rest %.4f eye distances, closed below %.2f\n",
           l.rest_gap, CLOSED_GAP);
    int failed = 0;
    for (size_t v = 0; v < VOICE_COUNT; v++)
        failed |= check_voice(&VOICES[v], &l);
    lips_close(&l);
    printf("%s\n", failed ? "metrics check FAILED" : "metrics check passed");
    return failed ? 1 : 0;
}

static void usage(FILE *to)
{
    fprintf(to,
            "usage: %s [--no-timing] [--check-metrics]\n"
            "  Speaks %zu sentences with espeak-ng (en-us at 175 wpm, en at 200 wpm), listens\n"
            "  with PocketSphinx with and without the transcript, and prints how far the\n"
            "  recognised phonemes and the face's lips are from espeak-ng's truth.\n"
            "  --no-timing      leave out the times, so that two runs print the same\n"
            "  --check-metrics  no listening: the metrics on the truth against itself and\n"
            "                   against a copy 20 ms later, checked against known answers\n",
            PROGRAM, SYNC_SENTENCE_COUNT);
}

int main(int argc, char **argv)
{
    int timing = 1, check = 0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--no-timing") == 0) {
            timing = 0;
        } else if (strcmp(argv[i], "--check-metrics") == 0) {
            check = 1;
        } else if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            usage(stdout);
            return 0;
        } else {
            fprintf(stderr, "%s: unknown argument '%s'\n", PROGRAM, argv[i]);
            usage(stderr);
            return 2;
        }
    }
    return check ? check_metrics() : run_bench(timing);
}
