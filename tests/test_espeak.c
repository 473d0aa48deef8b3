/* The phoneme map against espeak-ng itself (built only when libespeak-ng is installed): a fixed
 * paragraph is spoken by several English voices, and every phoneme espeak-ng reports must map
 * to a phoneme and viseme; the timed phonemes of one voice then drive a face, whose lips must
 * shut at the middle of every P, B and M espeak-ng says. */
#include <espeak-ng/speak_lib.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* Words with every English consonant and vowel, and the r-coloured, syllabic and glottal
 * sounds that need the lossy maps. */
static const char PARAGRAPH[] =
    "The quick brown fox jumps over the lazy dog. She sells sea shells by the sea shore, "
    "a huge thought; measure the vision of your church, thank you! Where are the beautiful "
    "boys, Mary? Ring, sing, judge, hello, fire, hour, cure, near, square, start, north, force, "
    "bottle, button, ahead, pleasure, Victoria's cat was a hundred feet away. Would you buy "
    "my old bike for ninety-nine pounds and seven pence? Maybe, but the rhythm is a "
    "mystery. Loch, whether, gnome, psalm, sixth, twelfths.";

typedef struct heard {
    int count;
    char names[4096][9];
    int ms[4096];
    int end_ms;
} heard;

static int on_synth(short *wav, int samples, espeak_EVENT *ev)
{
    (void)wav;
    (void)samples;
    for (; ev->type != espeakEVENT_LIST_TERMINATED; ev++) {
        heard *h = ev->user_data;
        if (!h)
            continue;
        if (ev->type == espeakEVENT_PHONEME && h->count < 4096) {
            memcpy(h->names[h->count], ev->id.string, 8);
            h->names[h->count][8] = '\0';
            h->ms[h->count++] = ev->audio_position;
        } else if (ev->type == espeakEVENT_MSG_TERMINATED) {
            h->end_ms = ev->audio_position;
        }
    }
    return 0;
}

static int speak(const char *voice, heard *h)
{
    memset(h, 0, sizeof *h);
    if (espeak_SetVoiceByName(voice) != EE_OK)
        return 0;
    if (espeak_Synth(PARAGRAPH, sizeof PARAGRAPH, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, NULL, h) !=
        EE_OK)
        return 0;
    espeak_Synchronize();
    return 1;
}

static int setup(void **state)
{
    (void)state;
    if (espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, NULL, espeakINITIALIZE_PHONEME_EVENTS) <= 0)
        return -1;
    espeak_SetSynthCallback(on_synth);
    return 0;
}

static int teardown(void **state)
{
    (void)state;
    espeak_Terminate();
    return 0;
}

static void every_phoneme_espeak_ng_reports_maps_to_a_viseme(void **state)
{
    (void)state;
    static const char *const voices[] = {"en-us", "en", "en-gb-x-rp", "en-gb-scotland", "en-029"};
    static heard h;
    int spoken = 0, distinct = 0;
    char seen[512][9];
    for (size_t v = 0; v < sizeof voices / sizeof voices[0]; v++) {
        if (!speak(voices[v], &h)) {
            print_message("voice %s is not installed\n", voices[v]);
            continue;
        }
        spoken++;
        assert_true(h.count > 200);
        for (int i = 0; i < h.count; i++) {
            uint32_t id = UINT32_MAX;
            fm_error err;
            if (fm_phoneme_from_espeak(h.names[i], &id, &err) != FM_OK)
                fail_msg("voice %s: %s", voices[v], err.message);
            assert_true(fm_phoneme_viseme(id) < FM_VISEME_COUNT);
            int known = 0;
            for (int k = 0; k < distinct && !known; k++)
                known = strcmp(seen[k], h.names[i]) == 0;
            if (!known && distinct < 512)
                strcpy(seen[distinct++], h.names[i]);
        }
    }
    print_message("%d voices, %d distinct espeak-ng phonemes, all mapped\n", spoken, distinct);
    assert_true(spoken >= 1);
    assert_true(distinct >= 40);
}

static void lips_shut_at_every_bilabial_espeak_ng_says(void **state)
{
    (void)state;
    static heard h;
    assert_true(speak("en-us", &h));
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    fm_phonemes *ph = NULL;
    fm_track_desc td;
    fm_track_desc_default(&td);
    fm_track *track = NULL;
    assert_int_equal(fm_phonemes_create(f.rig, &pd, &ph, NULL), FM_OK);
    assert_int_equal(fm_track_create(ph, &td, &track, NULL), FM_OK);
    /* Each phoneme lasts until the next one starts; the last until the end of the audio. */
    int bilabials = 0;
    double centres[1024];
    for (int i = 0; i < h.count; i++) {
        double start = h.ms[i] / 1000.0;
        double end = (i + 1 < h.count ? h.ms[i + 1] : h.end_ms) / 1000.0;
        if (!(end > start))
            continue; /* espeak-ng reports some zero-length marks */
        uint32_t id;
        assert_int_equal(fm_phoneme_from_espeak(h.names[i], &id, NULL), FM_OK);
        fm_error err;
        if (fm_track_add_phoneme(track, start, end, id, 1.0f, &err) != FM_OK)
            fail_msg("phoneme %d '%s': %s", i, h.names[i], err.message);
        if (fm_phoneme_viseme(id) == 1 && bilabials < 1024) /* PP */
            centres[bilabials++] = 0.5 * (start + end);
    }
    uint32_t upper = fm_test_landmark(f.mesh, "lip_upper_mid");
    uint32_t lower = fm_test_landmark(f.mesh, "lip_lower_mid");
    double widest = 0.0, worst = 0.0;
    double end_time = fm_test_track_info(track).end_time;
    for (double t = 0.0; t < end_time; t += 0.01) {
        assert_int_equal(fm_face_set_track(f.face, track, t, NULL), FM_OK);
        fm_face_evaluate(f.face, f.pos, 12);
        double gap = f.pos[3 * upper + 1] - f.pos[3 * lower + 1];
        widest = gap > widest ? gap : widest;
    }
    for (int b = 0; b < bilabials; b++) {
        assert_int_equal(fm_face_set_track(f.face, track, centres[b], NULL), FM_OK);
        fm_face_evaluate(f.face, f.pos, 12);
        double gap = fabs(f.pos[3 * upper + 1] - f.pos[3 * lower + 1]);
        worst = gap > worst ? gap : worst;
    }
    print_message("%d bilabials in %.1f s of speech: widest lip gap %.1f mm, largest gap at a "
                  "bilabial centre %.3f mm\n",
                  bilabials, end_time, 1000.0 * widest, 1000.0 * worst);
    assert_true(bilabials >= 15);
    assert_true(widest > 0.005);
    assert_true(worst < 0.05 * widest);
    fm_track_destroy(track);
    fm_phonemes_destroy(ph);
    fm_test_fixture_close(&f);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(every_phoneme_espeak_ng_reports_maps_to_a_viseme),
        cmocka_unit_test(lips_shut_at_every_bilabial_espeak_ng_says),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
