/* The PocketSphinx listener of fm-sync (examples/listen.c) on speech whose answer is known:
 * espeak-ng speaks it and reports the time of every phoneme, the listener hears it. Built only
 * when PocketSphinx and espeak-ng are both installed (examples/CMakeLists.txt).
 *
 * espeak-ng cannot be started twice in one process (it hangs after espeak_Terminate), so the
 * suite speaks once, a short line of several words, and every test listens to that. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"
#include "listen.h"
#include "speak.h"

/* No comma: espeak-ng draws out a vowel before a pause until the model takes it for noise. */
#define LINE "Bob mama."
#define CENTRE_TOLERANCE 0.05 /* s: the bar for a bilabial "found" */

typedef struct fixture {
    listener *l;
    float *samples; /* at LISTEN_RATE */
    size_t count;
    segments truth; /* espeak-ng's own phonemes and times */
} fixture;

static fixture fx;

static void put16(unsigned char *p, unsigned v)
{
    p[0] = (unsigned char)(v & 0xff);
    p[1] = (unsigned char)(v >> 8);
}

static void put32(unsigned char *p, unsigned long v)
{
    put16(p, (unsigned)(v & 0xffff));
    put16(p + 2, (unsigned)(v >> 16));
}

static int setup(void **state)
{
    (void)state;
    memset(&fx, 0, sizeof fx);
    speech s;
    if (speak_synthesize("test_listen", "en-us", 0, LINE, &s) != 0)
        return -1;
    double duration = (double)s.sample_count / s.rate;
    fm_face *face = NULL;
    fm_track *track = NULL;
    fm_error err;
    fm_face_info fi = {.struct_size = sizeof fi};
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    if (fm_face_create(&fd, &face, &err) != FM_OK)
        return -1;
    fm_face_get_info(face, &fi);
    int built = fm_track_create(fi.phonemes, NULL, &track, &err) == FM_OK &&
                speak_build_track("test_listen", &s, duration, track, &fx.truth) == 0;
    fm_track_destroy(track);
    fm_face_destroy(face);
    if (!built)
        return -1;
    /* The audio as a WAV in memory, read at 16 kHz by the library as fm-sync reads a file. */
    size_t bytes = 44 + 2 * s.sample_count;
    unsigned char *wav = malloc(bytes);
    if (!wav)
        return -1;
    memcpy(wav, "RIFF", 4);
    put32(wav + 4, (unsigned long)(bytes - 8));
    memcpy(wav + 8, "WAVEfmt ", 8);
    put32(wav + 16, 16);
    put16(wav + 20, 1);
    put16(wav + 22, 1);
    put32(wav + 24, (unsigned long)s.rate);
    put32(wav + 28, (unsigned long)s.rate * 2);
    put16(wav + 32, 2);
    put16(wav + 34, 16);
    memcpy(wav + 36, "data", 4);
    put32(wav + 40, (unsigned long)(2 * s.sample_count));
    for (size_t i = 0; i < s.sample_count; i++)
        put16(wav + 44 + 2 * i, (unsigned)(unsigned short)s.samples[i]);
    speech_free(&s);
    fm_audio_desc ad;
    fm_audio_desc_default(&ad);
    ad.sample_rate = LISTEN_RATE;
    fm_audio *audio = NULL;
    fm_result r = fm_audio_parse(wav, bytes, "speech", &ad, &audio, &err);
    free(wav);
    if (r != FM_OK) {
        fprintf(stderr, "test_listen: %s\n", err.message);
        return -1;
    }
    fm_audio_info info = {.struct_size = sizeof info};
    fm_audio_get_info(audio, &info);
    fx.count = info.sample_count;
    fx.samples = malloc(fx.count * sizeof *fx.samples);
    if (fx.samples)
        memcpy(fx.samples, info.samples, fx.count * sizeof *fx.samples);
    fm_audio_destroy(audio);
    listen_options o;
    memset(&o, 0, sizeof o);
    o.quiet = 1;
    fx.l = listen_create("test_listen", &o);
    return fx.samples && fx.l ? 0 : -1;
}

static int teardown(void **state)
{
    (void)state;
    listen_destroy(fx.l);
    free(fx.samples);
    free(fx.truth.items);
    return 0;
}

static uint32_t phoneme(const char *name)
{
    uint32_t id = 0;
    fm_error err;
    assert_int_equal(fm_phoneme_find(name, &id, NULL, &err), FM_OK);
    return id;
}

static int is_bilabial(uint32_t p)
{
    return p == phoneme("P") || p == phoneme("B") || p == phoneme("M");
}

/* With the transcript the phones are the dictionary's, in order (CMUdict: bob B AA B, mama M
 * AA M AH), and each bilabial's centre lies within 50 ms of the centre of espeak-ng's. */
static void align_gives_the_transcripts_phones_with_bilabials_on_time(void **state)
{
    (void)state;
    listen_phones got;
    memset(&got, 0, sizeof got);
    size_t unknown = 99;
    assert_int_equal(listen_align(fx.l, fx.samples, fx.count, LINE, &got, &unknown), 0);
    assert_int_equal(unknown, 0);
    static const char *const want[] = {"B", "AA", "B", "M", "AA", "M", "AH"};
    assert_int_equal(got.count, COUNT_OF(want));
    for (size_t i = 0; i < got.count; i++) {
        assert_int_equal(got.items[i].phoneme, phoneme(want[i]));
        assert_string_equal(got.items[i].name, want[i]);
        assert_compare(got.items[i].start, <, got.items[i].end);
        if (i > 0)
            assert_compare(got.items[i - 1].end, <=, got.items[i].start + 1e-9);
    }
    /* The k-th bilabial heard against the k-th espeak-ng said. */
    size_t k = 0;
    for (size_t i = 0; i < fx.truth.count; i++) {
        const segment *t = &fx.truth.items[i];
        if (!is_bilabial(t->phoneme))
            continue;
        while (k < got.count && !is_bilabial(got.items[k].phoneme))
            k++;
        assert_true(k < got.count);
        double heard = 0.5 * (got.items[k].start + got.items[k].end);
        assert_near(heard, 0.5 * (t->start + t->end), CENTRE_TOLERANCE);
        k++;
    }
    listen_phones_free(&got);
}

/* A word the dictionary lacks is spelt by espeak-ng, and counted. */
static void align_spells_an_unknown_word_with_espeak(void **state)
{
    (void)state;
    listen_phones got;
    memset(&got, 0, sizeof got);
    size_t unknown = 0;
    assert_int_equal(listen_align(fx.l, fx.samples, fx.count, "Bob mamaxo.", &got, &unknown), 0);
    assert_int_equal(unknown, 1);
    assert_true(got.count >= 5); /* B AA B, then at least M ... M */
    assert_int_equal(got.items[0].phoneme, phoneme("B"));
    listen_phones_free(&got);
}

/* Free recognition, a phone recogniser without words, is far less sure than alignment: the
 * bar is that it hears speech and at least one of the four lip closures within 50 ms (it
 * finds two on this line; fm-sync-bench measures it properly). */
static void recognise_hears_a_lip_closure(void **state)
{
    (void)state;
    listen_phones got;
    memset(&got, 0, sizeof got);
    assert_int_equal(listen_recognise(fx.l, fx.samples, fx.count, &got), 0);
    assert_true(got.count > 0);
    size_t total = 0, found = 0;
    for (size_t i = 0; i < fx.truth.count; i++) {
        const segment *t = &fx.truth.items[i];
        if (!is_bilabial(t->phoneme))
            continue;
        total++;
        for (size_t k = 0; k < got.count; k++)
            if (is_bilabial(got.items[k].phoneme) &&
                fabs(0.5 * (got.items[k].start + got.items[k].end) - 0.5 * (t->start + t->end)) <=
                    CENTRE_TOLERANCE) {
                found++;
                break;
            }
    }
    assert_int_equal(total, 4); /* espeak-ng: b A: b m A: m @ */
    assert_true(found >= 1);
    listen_phones_free(&got);
}

/* Streaming in 100 ms chunks gives phones in order, each once, and each no later than the
 * margin plus one chunk after it ends (plus a frame of rounding). */
static void stream_gives_settled_phones_in_order_within_its_margin(void **state)
{
    (void)state;
    listen_phones got;
    memset(&got, 0, sizeof got);
    const size_t chunk = LISTEN_RATE / 10;
    assert_int_equal(listen_stream_begin(fx.l), 0);
    for (size_t i = 0; i < fx.count; i += chunk)
        assert_int_equal(listen_stream_feed(fx.l, fx.samples + i,
                                            fx.count - i < chunk ? fx.count - i : chunk, &got),
                         0);
    assert_int_equal(listen_stream_end(fx.l, &got), 0);
    assert_true(got.count > 0);
    for (size_t i = 1; i < got.count; i++)
        assert_compare(got.items[i - 1].end, <=, got.items[i].start + 1e-9);
    double mean, max;
    assert_int_equal(listen_stream_latency(fx.l, &mean, &max), 0);
    assert_compare(mean, <=, max);
    assert_compare(max, <=, LISTEN_STREAM_MARGIN + 0.1 + 0.01 + 1e-9);
    /* The other searches still work after a stream. */
    assert_int_equal(listen_recognise(fx.l, fx.samples, fx.count, &got), 0);
    listen_phones_free(&got);
}

/* Rhubarb's cues, by hand: rest until the first phone, one cue per change of shape, rest in
 * the gap and at the end. */
static void rhubarb_cues_rest_between_words_and_at_the_end(void **state)
{
    (void)state;
    listen_phone items[] = {{0.10, 0.20, phoneme("B"), "B"},
                            {0.20, 0.40, phoneme("AA"), "AA"},
                            {0.40, 0.45, phoneme("M"), "M"},
                            {0.45, 0.50, phoneme("P"), "P"},
                            {0.60, 0.70, phoneme("F"), "F"}};
    listen_phones p = {items, COUNT_OF(items), COUNT_OF(items)};
    listen_cues c;
    memset(&c, 0, sizeof c);
    assert_int_equal(listen_rhubarb_cues("test_listen", &p, &c), 0);
    static const struct {
        double start;
        char shape;
    } want[] = {{0.0, 'X'}, {0.1, 'A'}, {0.2, 'D'}, {0.4, 'A'}, {0.5, 'X'}, {0.6, 'G'}, {0.7, 'X'}};
    assert_int_equal(c.count, COUNT_OF(want));
    for (size_t i = 0; i < c.count; i++) {
        assert_near(c.items[i].start, want[i].start, 1e-12);
        assert_int_equal(c.items[i].shape, want[i].shape);
    }
    /* No phones: one X, which Rhubarb's readers take as an empty track. */
    listen_phones none = {NULL, 0, 0};
    assert_int_equal(listen_rhubarb_cues("test_listen", &none, &c), 0);
    assert_int_equal(c.count, 1);
    assert_int_equal(c.items[0].shape, 'X');
    listen_cues_free(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(align_gives_the_transcripts_phones_with_bilabials_on_time),
        cmocka_unit_test(align_spells_an_unknown_word_with_espeak),
        cmocka_unit_test(recognise_hears_a_lip_closure),
        cmocka_unit_test(stream_gives_settled_phones_in_order_within_its_margin),
        cmocka_unit_test(rhubarb_cues_rest_between_words_and_at_the_end),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
