/* Tracks (lib/speech/track.c) and the coarticulation model (lib/speech/coarticulation.c), and
 * speech mixed into faces (lib/face/face.c): hand-computed blends, the articulations that matter (lip closure at
 * bilabials, lower lip at F and V, rounding, jaw by vowel openness), smoothness, determinism,
 * streaming within the look-ahead, expression keys, and failing cleanly. */
/* fm_face_set_speech and fm_track_forget_before are experimental. */
#define FM_EXPERIMENTAL

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "coarticulation.h"
#include "fm_test.h"

/* ---- fixture --------------------------------------------------------------------------------- */

typedef struct speech {
    fm_test_fixture f;
    fm_phonemes *ph;
    fm_track *track;
    uint32_t units;        /* action units of the rig */
    float *values;         /* room for one evaluation */
    uint32_t upper, lower; /* lip_upper_mid, lip_lower_mid */
    uint32_t corner_l, corner_r;
} speech;

static void open_speech(speech *s)
{
    fm_test_fixture_open(&s->f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    fm_error err;
    if (fm_phonemes_create(s->f.rig, &pd, &s->ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = s->f.set;
    if (fm_track_create(s->ph, &td, &s->track, &err) != FM_OK)
        fail_msg("%s", err.message);
    s->units = fm_test_rig_info(s->f.rig).action_unit_count;
    s->values = calloc(s->units, sizeof(float));
    assert_non_null(s->values);
    s->upper = fm_test_landmark(s->f.mesh, "lip_upper_mid");
    s->lower = fm_test_landmark(s->f.mesh, "lip_lower_mid");
    s->corner_l = fm_test_landmark(s->f.mesh, "mouth_corner_l");
    s->corner_r = fm_test_landmark(s->f.mesh, "mouth_corner_r");
}

static void close_speech(speech *s)
{
    free(s->values);
    fm_track_destroy(s->track);
    fm_phonemes_destroy(s->ph);
    fm_test_fixture_close(&s->f);
}

static uint32_t id_of(const char *name)
{
    uint32_t id;
    assert_int_equal(fm_phoneme_find(name, &id, NULL, NULL), FM_OK);
    return id;
}

static uint32_t unit(const speech *s, const char *name)
{
    uint32_t i;
    assert_int_equal(fm_rig_find_action_unit(s->f.rig, name, &i), FM_OK);
    return i;
}

static uint32_t muscle(const speech *s, const char *name)
{
    uint32_t i;
    assert_int_equal(fm_muscles_find(s->f.layer, name, &i), FM_OK);
    return i;
}

/* The value viseme `viseme` gives unit `au` (0 when not listed). */
static double target(const speech *s, const char *viseme, const char *au)
{
    uint32_t v;
    fm_viseme_find(viseme, &v, NULL);
    fm_viseme_desc d;
    fm_viseme_desc_default(&d);
    assert_int_equal(fm_phonemes_get_viseme(s->ph, v, &d), FM_OK);
    for (uint32_t k = 0; k < d.count; k++)
        if (strcmp(d.action_units[k], au) == 0)
            return d.values[k];
    return 0.0;
}

static double lookahead(const fm_phonemes *ph)
{
    fm_phonemes_info info = {.struct_size = sizeof info};
    assert_int_equal(fm_phonemes_get_info(ph, &info), FM_OK);
    return info.lookahead;
}

/* A face over the rig and expression set (either may be NULL: a ready face), with the
 * allocator (NULL: malloc). */
static fm_result face_over(const fm_rig *rig, const fm_expressions *set,
                           const fm_allocator *allocator, fm_face **out, fm_error *err)
{
    fm_face_desc d;
    fm_face_desc_default(&d);
    d.rig = rig;
    d.expressions = set;
    d.allocator = allocator;
    return fm_face_create(&d, out, err);
}

/* A spoken sequence: phonemes back to back from `start`, each with its own duration; the
 * centres are returned in centre[]. */
typedef struct spoken {
    const char *phoneme;
    double duration;
} spoken;

static void say(speech *s, double start, const spoken *seq, size_t n, double *centre)
{
    double t = start;
    for (size_t i = 0; i < n; i++) {
        fm_error err;
        if (fm_track_add_phoneme(s->track, t, t + seq[i].duration, id_of(seq[i].phoneme), 1.0f,
                                 &err) != FM_OK)
            fail_msg("%s", err.message);
        if (centre)
            centre[i] = t + 0.5 * seq[i].duration;
        t += seq[i].duration;
    }
}

/* Poses the fixture's face from the track at t. */
static void pose_at(speech *s, double t)
{
    fm_error err;
    if (fm_face_set_track(s->f.face, s->track, t, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(fm_face_evaluate(s->f.face, s->f.pos, 12), FM_OK);
}

/* The vertical lip gap at the middle of the mouth (upper lip above lower: positive). */
static double lip_gap(const speech *s)
{
    return s->f.pos[3 * s->upper + 1] - s->f.pos[3 * s->lower + 1];
}

static double mouth_width(const float *p, const speech *s)
{
    return fabs(p[3 * s->corner_l] - p[3 * s->corner_r]);
}

/* Durations as a synthesizer gives them at a normal rate: consonants 55-90 ms, vowels
 * 90-180 ms. Every bilabial here sits between two other sounds. */
static const spoken SENTENCE[] = {
    {"sil", 0.20}, {"M", 0.07}, {"AA", 0.15}, {"M", 0.08},   {"AA", 0.14}, {"B", 0.06},
    {"IY", 0.11},  {"P", 0.08}, {"EH", 0.12}, {"F", 0.09},   {"AA", 0.15}, {"V", 0.07},
    {"UW", 0.14},  {"W", 0.07}, {"OW", 0.17}, {"S", 0.10},   {"UW", 0.13}, {"M", 0.08},
    {"IY", 0.13},  {"T", 0.06}, {"AH", 0.09}, {"P", 0.07},   {"AO", 0.16}, {"B", 0.07},
    {"ER", 0.12},  {"M", 0.09}, {"OY", 0.18}, {"sil", 0.30},
};

static int is_bilabial(const char *p)
{
    return !strcmp(p, "P") || !strcmp(p, "B") || !strcmp(p, "M");
}

static int is_vowel(const char *p)
{
    static const char *const vowels[] = {"AA", "AE", "AH", "AO", "AW", "AY", "EH", "ER",
                                         "EY", "IH", "IY", "OW", "OY", "UH", "UW"};
    for (size_t i = 0; i < COUNT_OF(vowels); i++)
        if (!strcmp(p, vowels[i]))
            return 1;
    return 0;
}

/* ---- the model's shapes, by hand --------------------------------------------------------------- */

static void window_is_flat_mid_segment_and_falls_to_zero_at_its_reach(void **state)
{
    (void)state;
    /* Segment [1, 3): centre 2, half 1, flat to 0.5 from the centre, support to 1 + 0.5. */
    assert_near(fm__window(2.0, 1.0, 3.0, 0.5), 1.0, 0.0);
    assert_near(fm__window(2.5, 1.0, 3.0, 0.5), 1.0, 0.0);
    assert_near(fm__window(1.5, 1.0, 3.0, 0.5), 1.0, 0.0);
    assert_near(fm__window(3.5, 1.0, 3.0, 0.5), 0.0, 0.0);
    assert_near(fm__window(0.5, 1.0, 3.0, 0.5), 0.0, 0.0);
    assert_near(fm__window(9.0, 1.0, 3.0, 0.5), 0.0, 0.0);
    /* With reach 1 the fall runs from d = 0.5 to 2; half way (d = 1.25): 0.5 (1 + cos(pi / 2)). */
    assert_near(fm__window(2.0 + 1.25, 1.0, 3.0, 1.0), 0.5, 1e-12);
    /* A quarter down: 0.5 (1 + cos(pi / 4)). */
    assert_near(fm__window(2.5 + 0.25, 1.0, 3.0, 0.5), 0.5 * (1.0 + sqrt(0.5)), 1e-12);
    /* Symmetric about the centre, and its slope is continuous at both ends of the fall. */
    for (double d = 0.0; d < 2.0; d += 0.0625)
        assert_near(fm__window(2.0 + d, 1.0, 3.0, 0.5), fm__window(2.0 - d, 1.0, 3.0, 0.5), 0.0);
    double h = 1e-6;
    assert_near(fm__window(2.5 + h, 1.0, 3.0, 0.5), 1.0, 1e-9);
    assert_near(fm__window(3.5 - h, 1.0, 3.0, 0.5), 0.0, 1e-9);
    /* Presence: 1 on the segment, smoothstep ramps around it, 0.5 half way. */
    assert_float_equal(fm__presence_of(1.0, 1.0, 3.0), 1.0, 0.0);
    assert_float_equal(fm__presence_of(3.0, 1.0, 3.0), 1.0, 0.0);
    assert_near(fm__presence_of(1.0 - 0.5 * FM__PRESENCE_RISE, 1.0, 3.0), 0.5, 1e-12);
    assert_near(fm__presence_of(3.0 + 0.5 * FM__PRESENCE_FALL, 1.0, 3.0), 0.5, 1e-12);
    assert_near(fm__presence_of(3.0 + FM__PRESENCE_FALL, 1.0, 3.0), 0.0, 0.0);
    assert_near(fm__presence_of(1.0 - FM__PRESENCE_RISE, 1.0, 3.0), 0.0, 0.0);
    assert_near(fm__smoothstep(0.25), 0.15625, 0.0);
}

static void a_lone_vowel_reaches_its_viseme_less_the_rest_share(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    spoken aa[1] = {{"AA", 1.0}};
    say(&s, 0.0, aa, 1, NULL);
    float presence = -1.0f;
    assert_int_equal(fm_track_evaluate(s.track, 0.5, s.values, s.units, &presence), FM_OK);
    /* Mean of the vowel's target (dominance D) and rest (0, dominance r): D t / (D + r). */
    double jaw = fm__dominance(FM__CLASS_VOWEL, FM__ART_JAW);
    double lips = fm__dominance(FM__CLASS_VOWEL, FM__ART_LIPS);
    double r = FM__REST_DOMINANCE;
    assert_near(s.values[unit(&s, "AU26")], jaw * target(&s, "aa", "AU26") / (jaw + r), 1e-6);
    assert_near(s.values[unit(&s, "AU25")], lips * target(&s, "aa", "AU25") / (lips + r), 1e-6);
    assert_true(s.values[unit(&s, "AU26")] > 0.99f);
    assert_near(presence, 1.0f, 0.0);
    /* Units no viseme uses are 0. */
    assert_float_equal(s.values[unit(&s, "AU12")], 0.0f, 0.0);
    assert_float_equal(s.values[unit(&s, "AU1")], 0.0f, 0.0);
    /* Weight 0.5 halves every target; weight 2 doubles it but no value goes past 1. */
    fm_track_clear(s.track);
    assert_int_equal(fm_track_add_phoneme(s.track, 0.0, 1.0, id_of("AA"), 0.5f, NULL), FM_OK);
    fm_track_evaluate(s.track, 0.5, s.values, s.units, NULL);
    assert_near(s.values[unit(&s, "AU26")], 0.5 * jaw * target(&s, "aa", "AU26") / (jaw + r), 1e-6);
    fm_track_clear(s.track);
    assert_int_equal(fm_track_add_phoneme(s.track, 0.0, 1.0, id_of("AA"), 2.0f, NULL), FM_OK);
    fm_track_evaluate(s.track, 0.5, s.values, s.units, NULL);
    assert_near(s.values[unit(&s, "AU26")], jaw * 1.0 / (jaw + r), 1e-6);
    /* AU25's doubled 0.6 is held at 1 too. */
    assert_true(2.0 * target(&s, "aa", "AU25") > 1.0);
    assert_near(s.values[unit(&s, "AU25")], lips * 1.0 / (lips + r), 1e-6);
    close_speech(&s);
}

static void neighbours_blend_by_their_dominance_at_the_boundary(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    /* AA over [0, 0.2), IY over [0.2, 0.4). At t = 0.2 both windows are equal (same class,
     * same length, same distance), so AU26 is the plain mean of their targets, less rest. */
    spoken two[2] = {{"AA", 0.2}, {"IY", 0.2}};
    say(&s, 0.0, two, 2, NULL);
    fm_track_evaluate(s.track, 0.2, s.values, s.units, NULL);
    double reach = fm__reach(FM__CLASS_VOWEL);
    double u = (0.1 - 0.05) / (0.1 + reach - 0.05);
    double w = 0.5 * (1.0 + cos(3.14159265358979323846 * u));
    double d = w * fm__dominance(FM__CLASS_VOWEL, FM__ART_JAW);
    double expected =
        d * (target(&s, "aa", "AU26") + target(&s, "ih", "AU26")) / (2.0 * d + FM__REST_DOMINANCE);
    assert_near(s.values[unit(&s, "AU26")], expected, 1e-6);
    /* A quarter of the way into IY, IY weighs more: the value is between the mean and IY's. */
    fm_track_evaluate(s.track, 0.25, s.values, s.units, NULL);
    assert_true(s.values[unit(&s, "AU26")] < expected);
    assert_true(s.values[unit(&s, "AU26")] > target(&s, "ih", "AU26"));
    close_speech(&s);
}

/* ---- articulations ------------------------------------------------------------------------------ */

/* The open value of the lip gap: at the centre of a long AA. */
static double open_gap(speech *s)
{
    fm_track_clear(s->track);
    spoken aa[1] = {{"AA", 0.4}};
    say(s, 0.0, aa, 1, NULL);
    pose_at(s, 0.2);
    double gap = lip_gap(s);
    fm_track_clear(s->track);
    return gap;
}

/* Lip gap at every bilabial centre under `expression` (NULL: none) as a share of the open
 * gap; and the smallest share at a vowel centre. */
static void check_closure(const char *expression, float weight)
{
    speech s;
    open_speech(&s);
    double open = open_gap(&s);
    assert_true(open > 0.005); /* the open mouth parts the lips by millimetres */
    if (expression)
        assert_int_equal(fm_face_set_expression(s.f.face, expression, weight, NULL), FM_OK);
    double centre[COUNT_OF(SENTENCE)];
    say(&s, 0.0, SENTENCE, COUNT_OF(SENTENCE), centre);
    double worst_closed = 0.0, least_open = 1.0;
    int bilabials = 0;
    for (size_t i = 0; i < COUNT_OF(SENTENCE); i++) {
        pose_at(&s, centre[i]);
        double share = fabs(lip_gap(&s)) / open;
        if (is_bilabial(SENTENCE[i].phoneme)) {
            bilabials++;
            worst_closed = share > worst_closed ? share : worst_closed;
        } else if (is_vowel(SENTENCE[i].phoneme)) {
            least_open = share < least_open ? share : least_open;
        }
    }
    print_message("%s: %d bilabials, worst gap %.2f%% of open (%.1f mm); least open vowel %.0f%%\n",
                  expression ? expression : "no expression", bilabials, 100.0 * worst_closed,
                  1000.0 * open, 100.0 * least_open);
    assert_int_equal(bilabials, 8);
    assert_true(worst_closed < 0.05);
    assert_true(least_open > 0.1); /* ER, r-coloured, is the least open vowel */
    close_speech(&s);
}

static void lips_close_at_every_bilabial_centre_and_open_at_every_vowel(void **state)
{
    (void)state;
    check_closure(NULL, 0.0f);
}

static void bilabial_closure_wins_over_a_smile_and_over_surprise(void **state)
{
    (void)state;
    check_closure("smile", 1.0f);
    check_closure("surprise", 1.0f);
    check_closure("horror", 1.0f);
    check_closure("happiness", 1.0f);
}

static void the_lower_lip_meets_the_upper_teeth_at_f_and_v(void **state)
{
    (void)state;
    /* The upper incisors' edge sits at the rest lip line: at F and V the lower lip stays on
     * that line (within 1 mm) while the upper lip lifts off it (by 1.5 mm or more somewhere),
     * so the lower lip touches teeth, not lip. */
    speech s;
    open_speech(&s);
    double centre[COUNT_OF(SENTENCE)];
    say(&s, 0.0, SENTENCE, COUNT_OF(SENTENCE), centre);
    fm_vertex_group_desc group = fm_test_group_at(s.f.mesh, fm_test_group(s.f.mesh, "lips_upper"));
    const uint32_t *upper = group.vertices;
    uint32_t n = group.count;
    int seen = 0;
    for (size_t i = 0; i < COUNT_OF(SENTENCE); i++) {
        if (strcmp(SENTENCE[i].phoneme, "F") && strcmp(SENTENCE[i].phoneme, "V"))
            continue;
        seen++;
        pose_at(&s, centre[i]);
        double lower_drop = s.f.rest[3 * s.lower + 1] - s.f.pos[3 * s.lower + 1];
        assert_near(lower_drop, 0.0, 0.001);
        double lift = 0.0;
        for (uint32_t k = 0; k < n; k++) {
            double dy = s.f.pos[3 * upper[k] + 1] - s.f.rest[3 * upper[k] + 1];
            lift = dy > lift ? dy : lift;
        }
        assert_true(lift > 0.0015);
        /* The jaw is nearly shut. */
        float act[64];
        assert_true(s.f.muscles <= 64);
        fm_face_get_activations(s.f.face, act, s.f.muscles);
        assert_true(act[muscle(&s, "jaw")] < 0.05f);
    }
    assert_int_equal(seen, 2);
    close_speech(&s);
}

static void lips_round_at_uw_ow_and_w(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    double centre[COUNT_OF(SENTENCE)];
    say(&s, 0.0, SENTENCE, COUNT_OF(SENTENCE), centre);
    double rest_width = mouth_width(s.f.rest, &s);
    int seen = 0;
    for (size_t i = 0; i < COUNT_OF(SENTENCE); i++) {
        const char *p = SENTENCE[i].phoneme;
        if (strcmp(p, "UW") && strcmp(p, "OW") && strcmp(p, "W"))
            continue;
        seen++;
        pose_at(&s, centre[i]);
        /* Narrower by 5% or more; at UW and W, whose jaw is nearly shut, the lower lip also
         * pushes forward by 2 mm or more (at OW the open jaw draws it back). */
        assert_true(mouth_width(s.f.pos, &s) < 0.95 * rest_width);
        if (strcmp(p, "OW"))
            assert_true(s.f.pos[3 * s.lower + 2] - s.f.rest[3 * s.lower + 2] > 0.002);
    }
    assert_int_equal(seen, 4);
    /* Spread vowels widen instead. */
    pose_at(&s, centre[6]); /* IY */
    assert_true(mouth_width(s.f.pos, &s) > rest_width);
    close_speech(&s);
}

static void jaw_opening_follows_vowel_openness(void **state)
{
    (void)state;
    /* The same consonant frame around each vowel: AA > EH > IY, each clearly. */
    speech s;
    open_speech(&s);
    static const char *const vowels[3] = {"AA", "EH", "IY"};
    float jaw[3];
    for (int v = 0; v < 3; v++) {
        fm_track_clear(s.track);
        spoken seq[3] = {{"T", 0.07}, {vowels[v], 0.13}, {"T", 0.07}};
        double centre[3];
        say(&s, 0.0, seq, 3, centre);
        pose_at(&s, centre[1]);
        float act[64];
        fm_face_get_activations(s.f.face, act, s.f.muscles);
        jaw[v] = act[muscle(&s, "jaw")];
    }
    print_message("jaw at AA %.3f, EH %.3f, IY %.3f\n", (double)jaw[0], (double)jaw[1],
                  (double)jaw[2]);
    assert_true(jaw[0] > 1.4f * jaw[1]);
    assert_true(jaw[1] > 1.4f * jaw[2]);
    assert_true(jaw[2] > 0.02f);
    close_speech(&s);
}

/* ---- smoothness, determinism, streaming ---------------------------------------------------------- */

static void output_is_continuous_and_per_frame_change_is_bounded(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    say(&s, 0.0, SENTENCE, COUNT_OF(SENTENCE), NULL);
    double end = fm_test_track_info(s.track).end_time;
    float *prev = calloc(s.units, sizeof(float));
    assert_non_null(prev);
    /* At 1 ms steps no unit moves more than 0.05: a stepped (held) mouth would jump by whole
     * target differences (up to 1) from one millisecond to the next. */
    double worst_ms = 0.0, worst_frame = 0.0;
    for (int i = 0; i <= (int)(end * 1000.0) + 400; i++) {
        fm_track_evaluate(s.track, i * 0.001, s.values, s.units, NULL);
        for (uint32_t a = 0; i > 0 && a < s.units; a++) {
            double d = fabs(s.values[a] - prev[a]);
            worst_ms = d > worst_ms ? d : worst_ms;
        }
        memcpy(prev, s.values, s.units * sizeof(float));
    }
    /* At 60 frames a second the jaw must still go from wide open (AU26 1) to shut for a lip
     * consonant within that consonant's fall: half its half-length plus its reach, about
     * 80 ms. A half cosine of height 1 over 80 ms moves at most pi / (2 * 0.08) / 60 = 0.33
     * per frame; the blend with the neighbours adds a little. A held (stepped) mouth would
     * move 1 in one frame. */
    for (int i = 0; i <= (int)(end * 60.0) + 30; i++) {
        fm_track_evaluate(s.track, i / 60.0, s.values, s.units, NULL);
        for (uint32_t a = 0; i > 0 && a < s.units; a++) {
            double d = fabs(s.values[a] - prev[a]);
            worst_frame = d > worst_frame ? d : worst_frame;
        }
        memcpy(prev, s.values, s.units * sizeof(float));
    }
    print_message("largest unit change: %.4f per ms, %.3f per 60 fps frame\n", worst_ms,
                  worst_frame);
    assert_true(worst_ms < 0.05);
    assert_true(worst_frame < 0.45);
    free(prev);
    close_speech(&s);
}

static void evaluation_is_deterministic_and_keeps_no_state(void **state)
{
    (void)state;
    speech a, b;
    open_speech(&a);
    open_speech(&b);
    say(&a, 0.0, SENTENCE, COUNT_OF(SENTENCE), NULL);
    say(&b, 0.0, SENTENCE, COUNT_OF(SENTENCE), NULL);
    float *first = calloc(a.units, sizeof(float));
    assert_non_null(first);
    for (int i = 300; i >= 0; i--) { /* backwards, then forwards on the other track */
        double t = i * 0.011;
        fm_track_evaluate(a.track, t, first, a.units, NULL);
        fm_track_evaluate(b.track, t, b.values, b.units, NULL);
        assert_memory_equal(first, b.values, a.units * sizeof(float));
        fm_track_evaluate(a.track, t, a.values, a.units, NULL);
        assert_memory_equal(first, a.values, a.units * sizeof(float));
    }
    free(first);
    close_speech(&b);
    close_speech(&a);
}

static void streamed_output_is_final_once_the_lookahead_is_pushed(void **state)
{
    (void)state;
    speech full, live, late;
    open_speech(&full);
    open_speech(&live);
    open_speech(&late);
    say(&full, 0.0, SENTENCE, COUNT_OF(SENTENCE), NULL);
    double ahead = lookahead(full.ph);
    uint32_t n = fm_test_track_info(full.track).phoneme_count, pushed = 0, pushed_late = 0;
    float *want = calloc(full.units, sizeof(float));
    assert_non_null(want);
    int differs_without_lookahead = 0;
    for (int frame = 0; frame < 240; frame++) {
        double t = frame / 60.0;
        /* The synthesizer has reported every phoneme that starts before t + lookahead. */
        fm_timed_phoneme p;
        while (pushed < n && fm_track_get_phoneme(full.track, pushed, &p) == FM_OK &&
               p.start < t + ahead) {
            assert_int_equal(
                fm_track_add_phoneme(live.track, p.start, p.end, p.phoneme, p.weight, NULL), FM_OK);
            pushed++;
        }
        while (pushed_late < n && fm_track_get_phoneme(full.track, pushed_late, &p) == FM_OK &&
               p.start <= t) {
            assert_int_equal(
                fm_track_add_phoneme(late.track, p.start, p.end, p.phoneme, p.weight, NULL), FM_OK);
            pushed_late++;
        }
        float p_full, p_live;
        fm_track_evaluate(full.track, t, want, full.units, &p_full);
        fm_track_evaluate(live.track, t, live.values, live.units, &p_live);
        assert_memory_equal(want, live.values, full.units * sizeof(float));
        assert_float_equal(p_full, p_live, 0.0);
        fm_track_evaluate(late.track, t, late.values, late.units, NULL);
        differs_without_lookahead |= memcmp(want, late.values, full.units * sizeof(float)) != 0;
        /* Forgetting the past keeps the live track small and changes nothing from now on. */
        assert_int_equal(fm_track_forget_before(live.track, t), FM_OK);
        fm_track_evaluate(live.track, t, live.values, live.units, NULL);
        assert_memory_equal(want, live.values, full.units * sizeof(float));
        assert_in_range(fm_test_track_info(live.track).phoneme_count, 0, 12);
    }
    assert_true(differs_without_lookahead); /* the look-ahead is needed, not just allowed */
    free(want);
    close_speech(&late);
    close_speech(&live);
    close_speech(&full);
}

static void silence_returns_to_rest_and_presence_falls(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    spoken seq[3] = {{"HH", 0.08}, {"AA", 0.2}, {"sil", 1.0}};
    say(&s, 1.0, seq, 3, NULL);
    float presence;
    fm_track_evaluate(s.track, 0.5, s.values, s.units, &presence);
    for (uint32_t a = 0; a < s.units; a++)
        assert_near(s.values[a], 0.0f, 0.0);
    assert_near(presence, 0.0f, 0.0);
    fm_track_evaluate(s.track, 1.0 - 0.5 * FM__PRESENCE_RISE, s.values, s.units, &presence);
    assert_near(presence, 0.5, 1e-6);
    fm_track_evaluate(s.track, 1.2, s.values, s.units, &presence);
    assert_near(presence, 1.0f, 0.0);
    /* The explicit silence is not speech: presence falls after AA ends at 1.28. */
    fm_track_evaluate(s.track, 1.28 + 0.5 * FM__PRESENCE_FALL, s.values, s.units, &presence);
    assert_near(presence, 0.5, 1e-6);
    fm_track_evaluate(s.track, 1.9, s.values, s.units, &presence);
    assert_near(presence, 0.0f, 0.0);
    for (uint32_t a = 0; a < s.units; a++)
        assert_near(s.values[a], 0.0f, 0.0); /* silence's target is rest */
    close_speech(&s);
}

/* ---- expression keys ------------------------------------------------------------------------------ */

static void expression_keys_ease_from_one_to_the_next(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    /* Added out of order; the second key at 1.0 replaces the first. */
    assert_int_equal(fm_track_add_expression_key(s.track, 1.0, "smile", 0.3f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s.track, 0.0, "smile", 0.0f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s.track, 1.0, "smile", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s.track, 0.5, "frown", 0.4f, NULL), FM_OK);
    assert_int_equal(fm_test_track_info(s.track).key_count, 3);
    uint32_t n = fm_test_expressions_info(s.f.set).expression_count, smile, frown, kiss;
    fm_expressions_find(s.f.set, "smile", &smile);
    fm_expressions_find(s.f.set, "frown", &frown);
    fm_expressions_find(s.f.set, "kiss", &kiss);
    float *w = calloc(n, sizeof(float));
    assert_non_null(w);
    static const double times[5] = {-1.0, 0.0, 0.25, 0.5, 2.0};
    static const float smile_at[5] = {0.0f, 0.0f, 0.15625f, 0.5f, 1.0f}; /* smoothstep */
    for (int i = 0; i < 5; i++) {
        w[kiss] = 0.77f;
        assert_int_equal(fm_track_evaluate_expressions(s.track, times[i], w, n), FM_OK);
        assert_near(w[smile], smile_at[i], 1e-6f);
        assert_float_equal(w[frown], 0.4f, 0.0); /* one key: held everywhere */
        assert_float_equal(w[kiss], 0.77f, 0.0); /* no key: left as it was */
    }
    /* On a face: the keyed weight is what setting the expression directly gives. */
    pose_at(&s, 0.25);
    float *a = calloc(s.f.muscles, sizeof(float)), *b = calloc(s.f.muscles, sizeof(float));
    assert_non_null(a);
    assert_non_null(b);
    fm_face_get_activations(s.f.face, a, s.f.muscles);
    fm_face *direct = NULL;
    assert_int_equal(face_over(s.f.rig, s.f.set, NULL, &direct, NULL), FM_OK);
    fm_face_set_expression(direct, "smile", 0.15625f, NULL);
    fm_face_set_expression(direct, "frown", 0.4f, NULL);
    fm_face_get_activations(direct, b, s.f.muscles);
    for (uint32_t m = 0; m < s.f.muscles; m++)
        assert_near(a[m], b[m], 1e-6f);
    fm_face_destroy(direct);
    free(a);
    free(b);
    /* Errors: unknown name, bad weight, not finite; nothing added. */
    fm_error err;
    assert_int_equal(fm_track_add_expression_key(s.track, 0.0, "grin", 0.5f, &err),
                     FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "'grin'"));
    assert_int_equal(fm_track_add_expression_key(s.track, 0.0, "smile", 1.5f, &err), FM_ERR_RANGE);
    assert_int_equal(fm_track_add_expression_key(s.track, NAN, "smile", 0.5f, &err),
                     FM_ERR_NOT_FINITE);
    /* Times far enough apart to overflow a difference are refused, not turned into NaN. */
    assert_int_equal(fm_track_add_expression_key(s.track, -1.7e308, "smile", 0.0f, &err),
                     FM_ERR_RANGE);
    assert_non_null(strstr(err.message, "within"));
    assert_int_equal(fm_track_add_expression_key(s.track, 2e9, "smile", 1.0f, &err), FM_ERR_RANGE);
    assert_int_equal(fm_track_add_expression_key(s.track, 0.0, NULL, 0.5f, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_test_track_info(s.track).key_count, 3);
    assert_int_equal(fm_track_evaluate_expressions(s.track, 0.0, w, n - 1), FM_ERR_INVALID_ARG);
    assert_float_equal(fm_test_track_info(s.track).end_time, 1.0, 0.0);
    /* Forgetting keeps the last key at or before the time, so later weights stay; a key
     * exactly at the time is that last key, and the one before it goes. */
    assert_int_equal(fm_track_forget_before(s.track, 1.0), FM_OK);
    assert_int_equal(fm_test_track_info(s.track).key_count, 2);
    assert_int_equal(fm_track_evaluate_expressions(s.track, 1.0, w, n), FM_OK);
    assert_float_equal(w[smile], 1.0f, 0.0);
    assert_float_equal(w[frown], 0.4f, 0.0);
    assert_int_equal(fm_track_forget_before(s.track, 1.5), FM_OK);
    assert_int_equal(fm_test_track_info(s.track).key_count, 2);
    assert_int_equal(fm_track_evaluate_expressions(s.track, 1.6, w, n), FM_OK);
    assert_float_equal(w[smile], 1.0f, 0.0);
    assert_float_equal(w[frown], 0.4f, 0.0);
    free(w);
    close_speech(&s);
}

static void a_track_without_expressions_takes_no_keys(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_track_desc td;
    fm_track_desc_default(&td);
    fm_track *bare = NULL;
    assert_int_equal(fm_track_create(s.ph, &td, &bare, NULL), FM_OK);
    fm_error err;
    assert_int_equal(fm_track_add_expression_key(bare, 0.0, "smile", 0.5f, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "no expressions"));
    assert_int_equal(fm_track_evaluate_expressions(bare, 0.0, NULL, 0), FM_OK);
    fm_track_destroy(bare);
    close_speech(&s);
}

/* ---- speech on a face ------------------------------------------------------------------------------ */

static void speech_takes_only_the_muscles_it_owns(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    say(&s, 0.0, SENTENCE, COUNT_OF(SENTENCE), NULL);
    uint32_t m = s.f.muscles;
    float *smile = calloc(m, sizeof(float)), *talk = calloc(m, sizeof(float)),
          *both = calloc(m, sizeof(float));
    assert_non_null(smile);
    assert_non_null(talk);
    assert_non_null(both);
    fm_face_set_expression(s.f.face, "smile", 0.8f, NULL);
    fm_face_set_action_unit(s.f.face, "AU2", 0.5f, NULL);
    fm_face_get_activations(s.f.face, smile, m);
    pose_at(&s, 0.33); /* inside the first AA: presence 1 */
    fm_face_get_activations(s.f.face, both, m);
    fm_face *quiet = NULL;
    assert_int_equal(face_over(s.f.rig, s.f.set, NULL, &quiet, NULL), FM_OK);
    assert_int_equal(fm_face_set_track(quiet, s.track, 0.33, NULL), FM_OK);
    fm_face_get_activations(quiet, talk, m);
    for (uint32_t i = 0; i < m; i++) {
        if (fm_test_owns(s.ph, i))
            assert_int_equal(fm_test_bits(both[i]), fm_test_bits(talk[i])); /* speech alone */
        else /* the smile and brow alone, bit for bit */
            assert_int_equal(fm_test_bits(both[i]), fm_test_bits(smile[i]));
    }
    assert_true(both[muscle(&s, "zygomatic_major_l")] > 0.5f);
    /* Half presence blends the owned muscles half way. */
    float presence;
    fm_track_evaluate(s.track, 0.33, s.values, s.units, &presence);
    assert_float_equal(presence, 1.0f, 0.0);
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, 0.5f, NULL), FM_OK);
    fm_face_get_activations(s.f.face, both, m);
    uint32_t jaw = muscle(&s, "jaw");
    assert_near(both[jaw], 0.5f * (smile[jaw] + talk[jaw]), 1e-6f);
    /* Clearing the speech gives back exactly the face without it. */
    assert_int_equal(fm_face_set_speech(s.f.face, NULL, NULL, 0, 0.0f, NULL), FM_OK);
    fm_face_get_activations(s.f.face, both, m);
    assert_memory_equal(both, smile, m * sizeof(float));
    /* So does presence 0 (in a long silence). */
    assert_int_equal(fm_face_set_track(s.f.face, s.track, 30.0, NULL), FM_OK);
    fm_face_get_activations(s.f.face, both, m);
    assert_memory_equal(both, smile, m * sizeof(float));
    /* Reset drops speech too. */
    pose_at(&s, 0.33);
    fm_face_reset(s.f.face);
    fm_face_get_activations(s.f.face, both, m);
    for (uint32_t i = 0; i < m; i++)
        assert_near(both[i], 0.0f, 0.0);
    fm_face_destroy(quiet);
    free(smile);
    free(talk);
    free(both);
    close_speech(&s);
}

static void bad_speech_input_leaves_the_face_unchanged(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    say(&s, 0.0, SENTENCE, COUNT_OF(SENTENCE), NULL);
    pose_at(&s, 0.5);
    uint32_t m = s.f.muscles;
    float *before = calloc(m, sizeof(float)), *after = calloc(m, sizeof(float));
    assert_non_null(before);
    assert_non_null(after);
    fm_face_get_activations(s.f.face, before, m);
    fm_track_evaluate(s.track, 0.5, s.values, s.units, NULL);
    fm_error err;
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units - 1, 1.0f, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, NULL, s.units, 1.0f, &err),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, 1.5f, &err),
                     FM_ERR_RANGE);
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, NAN, &err),
                     FM_ERR_NOT_FINITE);
    s.values[3] = 2.0f;
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, 1.0f, &err),
                     FM_ERR_RANGE);
    assert_non_null(strstr(err.message, "unit_values[3]"));
    s.values[3] = NAN;
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, 1.0f, &err),
                     FM_ERR_NOT_FINITE);
    assert_int_equal(fm_face_set_track(s.f.face, s.track, INFINITY, &err), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_face_set_track(s.f.face, NULL, 0.0, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_face_set_speech(NULL, s.ph, s.values, s.units, 1.0f, &err),
                     FM_ERR_INVALID_ARG);
    /* Another rig's phonemes or track. */
    speech other;
    open_speech(&other);
    fm_track_evaluate(other.track, 0.5, other.values, other.units, NULL);
    assert_int_equal(fm_face_set_speech(s.f.face, other.ph, other.values, other.units, 1.0f, &err),
                     FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "another rig"));
    assert_int_equal(fm_face_set_track(s.f.face, other.track, 0.5, &err), FM_ERR_INVALID_ARG);
    /* A keyed track over another expression set (same rig). */
    fm_expressions *set2 = NULL;
    assert_int_equal(fm_expressions_create(s.f.rig, NULL, &set2, NULL), FM_OK);
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = set2;
    fm_track *keyed = NULL;
    assert_int_equal(fm_track_create(s.ph, &td, &keyed, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(keyed, 0.0, "smile", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_track(s.f.face, keyed, 0.5, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "another expression set"));
    fm_face_get_activations(s.f.face, after, m);
    assert_memory_equal(before, after, m * sizeof(float));
    /* Nothing hidden changed either: a later setter resolves as on a face that never saw the
     * failed calls. */
    fm_face *clean = NULL;
    assert_int_equal(face_over(s.f.rig, s.f.set, NULL, &clean, NULL), FM_OK);
    assert_int_equal(fm_face_set_track(clean, s.track, 0.5, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(clean, "AU2", 0.5f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(s.f.face, "AU2", 0.5f, NULL), FM_OK);
    fm_face_get_activations(s.f.face, after, m);
    fm_face_get_activations(clean, before, m);
    assert_memory_equal(before, after, m * sizeof(float));
    fm_face_destroy(clean);
    fm_track_destroy(keyed);
    fm_expressions_destroy(set2);
    close_speech(&other);
    free(before);
    free(after);
    close_speech(&s);
}

/* ---- the track's own checks -------------------------------------------------------------------------- */

static void phonemes_must_come_in_time_order_with_sane_values(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_error err;
    uint32_t aa = id_of("AA");
    assert_int_equal(fm_track_add_phoneme(s.track, 1.0, 1.2, aa, 1.0f, &err), FM_OK);
    static const struct {
        double start, end;
        uint32_t id;
        float weight;
        fm_result code;
        const char *says;
    } cases[] = {
        {1.1, 1.3, 1, 1.0f, FM_ERR_RANGE, "before the previous"},
        {1.3, 1.3, 1, 1.0f, FM_ERR_RANGE, "not after its start"},
        {1.5, 1.4, 1, 1.0f, FM_ERR_RANGE, "not after its start"},
        {NAN, 1.4, 1, 1.0f, FM_ERR_NOT_FINITE, "finite"},
        {1.3, INFINITY, 1, 1.0f, FM_ERR_NOT_FINITE, "finite"},
        {1.3, 1.4, 1, NAN, FM_ERR_NOT_FINITE, "finite"},
        {1.3, 1.4, 1, -0.5f, FM_ERR_RANGE, "weight"},
        {1.3, 1.4, 1, 2.5f, FM_ERR_RANGE, "weight"},
        {1.3, 1.4, FM_PHONEME_COUNT, 1.0f, FM_ERR_INVALID_ARG, "40"},
    };
    for (size_t i = 0; i < COUNT_OF(cases); i++) {
        assert_int_equal(fm_track_add_phoneme(s.track, cases[i].start, cases[i].end, cases[i].id,
                                              cases[i].weight, &err),
                         cases[i].code);
        if (!strstr(err.message, cases[i].says))
            fail_msg("case %zu: \"%s\" lacks \"%s\"", i, err.message, cases[i].says);
        assert_int_equal(fm_test_track_info(s.track).phoneme_count, 1);
    }
    /* Touching the previous end and leaving a gap are both fine. */
    assert_int_equal(fm_track_add_phoneme(s.track, 1.2, 1.3, aa, 0.0f, &err), FM_OK);
    assert_int_equal(fm_track_add_phoneme(s.track, 2.0, 2.1, aa, 2.0f, &err), FM_OK);
    fm_timed_phoneme p = {-1.0, -1.0, 99, -1.0f};
    assert_int_equal(fm_track_get_phoneme(s.track, 2, &p), FM_OK);
    assert_float_equal(p.start, 2.0, 0.0);
    assert_float_equal(p.end, 2.1, 0.0);
    assert_int_equal(p.phoneme, aa);
    assert_float_equal(p.weight, 2.0f, 0.0);
    assert_int_equal(fm_track_get_phoneme(s.track, 3, &p), FM_ERR_INDEX_RANGE);
    assert_float_equal(p.start, 2.0, 0.0); /* nothing written */
    assert_int_equal(fm_track_get_phoneme(NULL, 0, &p), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_get_phoneme(s.track, 0, NULL), FM_ERR_INVALID_ARG);
    fm_track_info info = fm_test_track_info(s.track);
    assert_int_equal(info.phoneme_count, 3);
    assert_float_equal(info.end_time, 2.1, 0.0);
    assert_ptr_equal(info.phonemes, s.ph);
    assert_ptr_equal(info.expressions, s.f.set);
    assert_int_equal(fm_track_add_phoneme(NULL, 3.0, 3.1, aa, 1.0f, &err), FM_ERR_INVALID_ARG);
    /* Evaluation's own checks. */
    assert_int_equal(fm_track_evaluate(s.track, 0.0, s.values, s.units + 1, NULL),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_evaluate(s.track, NAN, s.values, s.units, NULL), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_track_evaluate(s.track, 0.0, NULL, s.units, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_evaluate(NULL, 0.0, s.values, s.units, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_forget_before(s.track, NAN), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_track_forget_before(NULL, 0.0), FM_ERR_INVALID_ARG);
    fm_track_clear(s.track);
    assert_int_equal(fm_test_track_info(s.track).phoneme_count, 0);
    assert_float_equal(fm_test_track_info(s.track).end_time, 0.0, 0.0);
    assert_int_equal(fm_track_add_phoneme(s.track, 0.0, 0.1, aa, 1.0f, &err), FM_OK);
    fm_track_clear(NULL);
    fm_track_destroy(NULL);
    close_speech(&s);
}

static fm_result make_track(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_track_desc d;
    fm_track_desc_default(&d);
    d.allocator = allocator;
    return fm_track_create(ctx, &d, (fm_track **)made, err);
}

static void pushing_within_capacity_never_allocates(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_test_alloc ta;
    void *made;
    fm_error err;
    long n = fm_test_fail_each_allocation(&ta, 10, make_track, s.ph, &made, &err);
    assert_int_equal(n, 4); /* three allocations (track, phonemes, keys) fail first */
    fm_track *t = made;
    long calls = ta.calls;
    uint32_t aa = id_of("AA");
    for (int i = 0; i < 256; i++)
        assert_int_equal(fm_track_add_phoneme(t, i * 0.125, (i + 1) * 0.125, aa, 1.0f, NULL),
                         FM_OK);
    for (int i = 0; i < 16; i++)
        assert_int_equal(fm_track_add_expression_key(t, i, "smile", 0.5f, NULL), FM_ERR_NOT_FOUND);
    assert_int_equal(ta.calls, calls);
    /* The 257th grows it; when that fails the track is as it was. */
    ta.fail_at = ta.calls + 1;
    assert_int_equal(fm_track_add_phoneme(t, 40.0, 40.1, aa, 1.0f, &err), FM_ERR_OUT_OF_MEMORY);
    assert_int_equal(fm_test_track_info(t).phoneme_count, 256);
    ta.fail_at = 0;
    assert_int_equal(fm_track_add_phoneme(t, 40.0, 40.1, aa, 1.0f, &err), FM_OK);
    assert_int_equal(fm_test_track_info(t).phoneme_count, 257);
    /* Forgetting and pushing again stays within the grown capacity. */
    calls = ta.calls;
    for (int i = 0; i < 2000; i++) {
        double t0 = 41.0 + i * 0.125;
        assert_int_equal(fm_track_add_phoneme(t, t0, t0 + 0.125, aa, 1.0f, NULL), FM_OK);
        assert_int_equal(fm_track_forget_before(t, t0), FM_OK);
    }
    assert_int_equal(ta.calls, calls);
    fm_track_destroy(t);
    assert_int_equal(ta.live_blocks, 0);
    close_speech(&s);
}

static void track_creation_checks_its_description(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_track_desc d;
    fm_track_desc_default(&d);
    assert_int_equal(d.phoneme_capacity, 256);
    assert_int_equal(d.key_capacity, 16);
    fm_track *t = (fm_track *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_track_create(NULL, &d, &t, &err), FM_ERR_INVALID_ARG);
    assert_null(t);
    assert_int_equal(fm_track_create(s.ph, &d, NULL, &err), FM_ERR_INVALID_ARG);
    d.struct_size = 3;
    t = (fm_track *)(uintptr_t)0x1;
    assert_int_equal(fm_track_create(s.ph, &d, &t, &err), FM_ERR_INVALID_ARG);
    assert_null(t);
    assert_non_null(strstr(err.message, "fm_track_create: desc->struct_size is 3"));
    fm_track_desc_default(&d);
    d.phoneme_capacity = (1u << 24) + 1;
    assert_int_equal(fm_track_create(s.ph, &d, &t, &err), FM_ERR_TOO_LARGE);
    fm_track_desc_default(&d);
    d.phoneme_capacity = 0;
    d.key_capacity = 0;
    assert_int_equal(fm_track_create(s.ph, &d, &t, &err), FM_OK); /* grows on first use */
    assert_int_equal(fm_track_add_phoneme(t, 0.0, 0.1, 1, 1.0f, NULL), FM_OK);
    fm_track_destroy(t);
    /* Expressions over another rig. */
    speech other;
    open_speech(&other);
    fm_track_desc_default(&d);
    d.expressions = other.f.set;
    assert_int_equal(fm_track_create(s.ph, &d, &t, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "different rigs"));
    close_speech(&other);
    close_speech(&s);
}

static void keys_alone_set_the_end_time_and_refuse_a_nan_time(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    assert_int_equal(fm_track_add_expression_key(s.track, 2.0, "smile", 0.5f, NULL), FM_OK);
    assert_float_equal(fm_test_track_info(s.track).end_time, 2.0, 0.0);
    assert_int_equal(fm_track_add_expression_key(s.track, 1.0, "smile", 1.0f, NULL), FM_OK);
    assert_float_equal(fm_test_track_info(s.track).end_time, 2.0, 0.0);
    uint32_t n = fm_test_expressions_info(s.f.set).expression_count;
    float *w = calloc(n, sizeof(float));
    assert_non_null(w);
    assert_int_equal(fm_track_evaluate_expressions(s.track, NAN, w, n), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_track_evaluate_expressions(s.track, INFINITY, w, n), FM_ERR_NOT_FINITE);
    for (uint32_t i = 0; i < n; i++)
        assert_near(w[i], 0.0f, 0.0); /* nothing written */
    free(w);
    /* And a face: a failed call, then a good one, leaves err as success. */
    fm_error err;
    assert_int_equal(fm_face_set_track(s.f.face, s.track, NAN, &err), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_face_set_track(s.f.face, s.track, 0.3, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    assert_int_equal(fm_face_set_speech(s.f.face, NULL, NULL, 0, 2.0f, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    close_speech(&s);
}

static void silent_speech_holds_the_mouth_exactly_at_rest(void **state)
{
    (void)state;
    /* Speech of all zeros at presence 1: every owned muscle exactly 0, whatever else the
     * face is told (a kiss and an open jaw here). */
    speech s;
    open_speech(&s);
    assert_int_equal(fm_face_set_expression(s.f.face, "kiss", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(s.f.face, "AU26", 1.0f, NULL), FM_OK);
    memset(s.values, 0, s.units * sizeof(float));
    assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, 1.0f, NULL), FM_OK);
    float act[64];
    fm_face_get_activations(s.f.face, act, s.f.muscles);
    int owned = 0;
    for (uint32_t i = 0; i < s.f.muscles; i++)
        if (fm_test_owns(s.ph, i)) {
            owned++;
            assert_near(act[i], 0.0f, 0.0);
        }
    assert_true(owned >= 9);
    close_speech(&s);
}

static void forgetting_everything_keeps_the_time_order(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    uint32_t aa = id_of("AA");
    assert_int_equal(fm_track_add_phoneme(s.track, 0.0, 1.0, aa, 1.0f, NULL), FM_OK);
    assert_int_equal(fm_track_forget_before(s.track, 5.0), FM_OK);
    assert_int_equal(fm_test_track_info(s.track).phoneme_count, 0);
    fm_error err;
    assert_int_equal(fm_track_add_phoneme(s.track, 0.5, 0.7, aa, 1.0f, &err), FM_ERR_RANGE);
    assert_non_null(strstr(err.message, "before the previous phoneme ends (1)"));
    assert_int_equal(fm_track_add_phoneme(s.track, 1.0, 1.2, aa, 1.0f, &err), FM_OK);
    /* Times beyond +-1e9 s are refused (1e9 itself is fine); clearing starts a new time line. */
    assert_int_equal(fm_track_add_phoneme(s.track, 1.2, 1e9, aa, 1.0f, &err), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s.track, -1e9, "smile", 1.0f, &err), FM_OK);
    fm_track_clear(s.track);
    assert_int_equal(fm_track_add_phoneme(s.track, 1.0, 1.2, aa, 1.0f, &err), FM_OK);
    assert_int_equal(fm_track_add_phoneme(s.track, 1.2, 2e9, aa, 1.0f, &err), FM_ERR_RANGE);
    assert_int_equal(fm_track_add_phoneme(s.track, 1e308, 1.5e308, aa, 1.0f, &err), FM_ERR_RANGE);
    fm_track_clear(s.track);
    assert_int_equal(fm_track_add_phoneme(s.track, 0.0, 0.1, aa, 1.0f, &err), FM_OK);
    /* A track of capacity 0 forgets with nothing to move. */
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.phoneme_capacity = 0;
    td.key_capacity = 0;
    fm_track *empty = NULL;
    assert_int_equal(fm_track_create(s.ph, &td, &empty, NULL), FM_OK);
    assert_int_equal(fm_track_forget_before(empty, 1.0), FM_OK);
    fm_track_destroy(empty);
    close_speech(&s);
}

static void the_model_constants_are_the_manuals(void **state)
{
    (void)state;
    /* docs/manual.md section 10.3, written out here: a change to the model must change both. */
    static const float table[FM__CLASS_COUNT][FM__ART_COUNT] = {
        {1, 1, 1, 1, 1, 1, 1},    {20, 20, 1, 2, 20, 1, 1},       {20, 20, 2, 2, 20, 1, 1},
        {3, 3, 30, 10, 3, 1, 2},  {3, 2, 0.3f, 0.3f, 1, 1, 8},   {10, 6, 10, 10, 3, 3, 2},
    };
    static const double reach[FM__CLASS_COUNT] = {0.05, 0.06, 0.06, 0.10, 0.05, 0.08};
    for (int k = 0; k < FM__CLASS_COUNT; k++) {
        assert_near(fm__reach((fm__phoneme_class)k), reach[k], 0.0);
        for (int a = 0; a < FM__ART_COUNT; a++) {
            assert_near(fm__dominance((fm__phoneme_class)k, (fm__articulator)a), table[k][a], 0.0);
            int critical = (k == FM__CLASS_BILABIAL || k == FM__CLASS_LABIODENTAL) &&
                           (a == FM__ART_JAW || a == FM__ART_LIPS || a == FM__ART_RAISE);
            assert_int_equal(fm__critical((fm__phoneme_class)k, (fm__articulator)a), critical);
        }
    }
    assert_near(FM__REST_DOMINANCE, 0.02f, 0.0);
    assert_float_equal(FM__PRESENCE_RISE, 0.12, 0.0);
    assert_float_equal(FM__PRESENCE_FALL, 0.25, 0.0);
    speech s;
    open_speech(&s);
    assert_near(lookahead(s.ph), 0.121, 1e-15); /* the rise, and a millisecond */
    close_speech(&s);
    /* The articulator of each FACS number. */
    static const struct {
        uint32_t number;
        fm__articulator art;
    } arts[] = {
        {26, FM__ART_JAW},    {27, FM__ART_JAW},    {23, FM__ART_LIPS},   {24, FM__ART_LIPS},
        {25, FM__ART_LIPS},   {28, FM__ART_LIPS},   {18, FM__ART_ROUND},  {22, FM__ART_ROUND},
        {12, FM__ART_SPREAD}, {14, FM__ART_SPREAD}, {20, FM__ART_SPREAD}, {10, FM__ART_RAISE},
        {16, FM__ART_RAISE},  {17, FM__ART_RAISE},  {1, FM__ART_OTHER},   {0, FM__ART_OTHER},
        {19, FM__ART_TONGUE}};
    for (size_t i = 0; i < COUNT_OF(arts); i++)
        assert_int_equal(fm__articulator_of(arts[i].number, "AU"), arts[i].art);
    /* FACS numbers no tongue raiser: the default rig's is known by its name. */
    assert_int_equal(fm__articulator_of(0, "tongue_up"), FM__ART_TONGUE);
    assert_int_equal(fm__articulator_of(0, NULL), FM__ART_OTHER);
}

static void the_s_of_sue_is_rounded_and_that_of_see_spread(void **state)
{
    (void)state;
    /* A lingual consonant takes the lips of its vowel: rounding (AU18) at the S centre follows
     * the UW after it, spreading (AU20) the IY. */
    speech s;
    open_speech(&s);
    static const spoken sue[3] = {{"sil", 0.2}, {"S", 0.1}, {"UW", 0.2}};
    static const spoken see[3] = {{"sil", 0.2}, {"S", 0.1}, {"IY", 0.2}};
    double centre[3];
    say(&s, 0.0, sue, 3, centre);
    fm_track_evaluate(s.track, centre[1], s.values, s.units, NULL);
    float sue_round = s.values[unit(&s, "AU18")], sue_spread = s.values[unit(&s, "AU20")];
    fm_track_clear(s.track);
    say(&s, 0.0, see, 3, centre);
    fm_track_evaluate(s.track, centre[1], s.values, s.units, NULL);
    float see_round = s.values[unit(&s, "AU18")], see_spread = s.values[unit(&s, "AU20")];
    print_message("S before UW: AU18 %.3f AU20 %.3f; before IY: AU18 %.3f AU20 %.3f\n",
                  (double)sue_round, (double)sue_spread, (double)see_round, (double)see_spread);
    assert_true(sue_round > 0.3f);     /* most of UW's 0.8 */
    assert_near(see_round, 0.0f, 0.0); /* nothing rounds */
    assert_true(see_spread > sue_spread + 0.1f);
    close_speech(&s);
}

static void presence_moves_an_overdriven_muscle_in_proportion(void **state)
{
    (void)state;
    /* Expressions that drive the jaw far past the end of its range: the blend starts from the
     * clamped value, so equal steps of presence move the jaw by equal steps. */
    speech s;
    open_speech(&s);
    static const char *const open[] = {"surprise", "horror", "fear"};
    for (int i = 0; i < 3; i++)
        assert_int_equal(fm_face_set_expression(s.f.face, open[i], 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(s.f.face, "AU26", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_set_action_unit(s.f.face, "AU27", 1.0f, NULL), FM_OK);
    uint32_t jaw = muscle(&s, "jaw");
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_ROTATION);
    assert_int_equal(fm_muscles_get_muscle(s.f.layer, jaw, &d, NULL), FM_OK);
    float act[64];
    memset(s.values, 0, s.units * sizeof(float)); /* speech: mouth at rest */
    for (int k = 0; k <= 4; k++) {
        float p = 0.25f * (float)k;
        assert_int_equal(fm_face_set_speech(s.f.face, s.ph, s.values, s.units, p, NULL), FM_OK);
        fm_face_get_activations(s.f.face, act, s.f.muscles);
        assert_near(act[jaw], (1.0f - p) * d.max_activation, 1e-6f);
    }
    close_speech(&s);
}

static fm_result make_face(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    const fm_test_fixture *f = ctx;
    return face_over(f->rig, f->set, allocator, (fm_face **)made, err);
}

static void keys_on_an_expression_added_later_need_room_that_may_fail(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_test_alloc ta;
    void *made;
    fm_test_fail_each_allocation(&ta, 10, make_face, &s.f, &made, NULL);
    fm_face *face = made;
    /* A new expression after the face was made, keyed on the track. */
    const char *units[1] = {"AU12"};
    const float values[1] = {1.0f};
    fm_expression_desc ed = fm_test_expression("grin", units, values, 1);
    assert_int_equal(fm_expressions_add(s.f.set, &ed, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s.track, 0.0, "grin", 0.8f, NULL), FM_OK);
    float *before = calloc(s.f.muscles, sizeof(float)), *after = calloc(s.f.muscles, sizeof(float));
    assert_non_null(before);
    assert_non_null(after);
    fm_face_get_activations(face, before, s.f.muscles);
    ta.fail_at = ta.calls + 1;
    fm_error err;
    assert_int_equal(fm_face_set_track(face, s.track, 0.5, &err), FM_ERR_OUT_OF_MEMORY);
    fm_face_get_activations(face, after, s.f.muscles);
    assert_memory_equal(before, after, s.f.muscles * sizeof(float));
    ta.fail_at = 0;
    assert_int_equal(fm_face_set_track(face, s.track, 0.5, &err), FM_OK);
    fm_face_get_activations(face, after, s.f.muscles);
    uint32_t zyg = muscle(&s, "zygomatic_major_l");
    assert_near(after[zyg], 0.8f, 1e-6f); /* grin's AU12 at 0.8 */
    free(before);
    free(after);
    fm_face_destroy(face);
    assert_int_equal(ta.live_blocks, 0);
    close_speech(&s);
}

static fm_result make_keyed_track(void *ctx, const fm_allocator *allocator, void **made,
                                  fm_error *err)
{
    speech *s = ctx;
    fm_track_desc d;
    fm_track_desc_default(&d);
    d.allocator = allocator;
    d.expressions = s->f.set;
    d.key_capacity = 1;
    return fm_track_create(s->ph, &d, (fm_track **)made, err);
}

static void a_key_that_cannot_grow_the_track_changes_nothing(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_test_alloc ta;
    void *made;
    fm_test_fail_each_allocation(&ta, 10, make_keyed_track, &s, &made, NULL);
    fm_track *t = made;
    assert_int_equal(fm_track_add_expression_key(t, 0.0, "smile", 0.5f, NULL), FM_OK);
    ta.fail_at = ta.calls + 1;
    fm_error err;
    assert_int_equal(fm_track_add_expression_key(t, 1.0, "smile", 1.0f, &err),
                     FM_ERR_OUT_OF_MEMORY);
    assert_int_equal(fm_test_track_info(t).key_count, 1);
    /* Replacing a key at the same time needs no room. */
    assert_int_equal(fm_track_add_expression_key(t, 0.0, "smile", 0.7f, &err), FM_OK);
    ta.fail_at = 0;
    assert_int_equal(fm_track_add_expression_key(t, 1.0, "smile", 1.0f, &err), FM_OK);
    assert_int_equal(fm_test_track_info(t).key_count, 2);
    fm_track_destroy(t);
    assert_int_equal(ta.live_blocks, 0);
    close_speech(&s);
}

/* ---- descriptors and info structs of any size ------------------------------------------------ */

static void a_null_desc_gives_an_empty_track_without_expressions(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    fm_track *t = (fm_track *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_track_create(s.ph, NULL, &t, &err), FM_OK);
    fm_track_info info = fm_test_track_info(t);
    assert_int_equal(info.phoneme_count, 0);
    assert_int_equal(info.key_count, 0);
    assert_ptr_equal(info.phonemes, s.ph);
    assert_null(info.expressions); /* no expressions: no keys */
    assert_int_equal(fm_track_add_expression_key(t, 0.0, "smile", 0.5f, NULL), FM_ERR_NOT_FOUND);
    assert_int_equal(fm_track_add_phoneme(t, 0.0, 0.1, id_of("AA"), 1.0f, NULL), FM_OK);
    fm_track_destroy(t);
    close_speech(&s);
}

static void fields_past_a_truncated_struct_size_take_their_defaults(void **state)
{
    (void)state;
    /* The desc ends before `allocator`: an allocator that fails every call is not used, and
     * the fields before it (the expressions, the capacities) are read. */
    speech s;
    open_speech(&s);
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 1);
    fm_track_desc d;
    fm_track_desc_default(&d);
    d.struct_size = offsetof(fm_track_desc, allocator);
    d.expressions = s.f.set;
    d.phoneme_capacity = 0;
    d.allocator = &ta.hooks;
    fm_track *t = NULL;
    fm_error err;
    if (fm_track_create(s.ph, &d, &t, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_int_equal(ta.calls, 0);
    assert_ptr_equal(fm_test_track_info(t).expressions, s.f.set);
    assert_int_equal(fm_track_add_expression_key(t, 0.0, "smile", 0.5f, NULL), FM_OK);
    fm_track_destroy(t);
    assert_int_equal(ta.calls, 0);
    close_speech(&s);
}

typedef struct newer_track_desc {
    fm_track_desc known;
    uint64_t unknown; /* a field of a newer header */
} newer_track_desc;

static void a_larger_struct_size_is_read_when_its_tail_is_zero_and_refused_otherwise(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    newer_track_desc d;
    memset(&d, 0, sizeof d);
    fm_track_desc_default(&d.known);
    d.known.struct_size = sizeof d;
    d.known.expressions = s.f.set;
    fm_track *t = NULL;
    fm_error err;
    if (fm_track_create(s.ph, &d.known, &t, &err) != FM_OK)
        fail_msg("%s", err.message);
    assert_ptr_equal(fm_test_track_info(t).expressions, s.f.set);
    fm_track_destroy(t);
    d.unknown = 1;
    t = (fm_track *)(uintptr_t)0x1;
    assert_int_equal(fm_track_create(s.ph, &d.known, &t, &err), FM_ERR_INVALID_ARG);
    assert_null(t);
    assert_non_null(strstr(err.message, "fm_track_create"));
    assert_non_null(strstr(err.message, "newer header"));
    close_speech(&s);
}

static void track_info_writes_no_further_than_its_struct_size(void **state)
{
    (void)state;
    speech s;
    open_speech(&s);
    assert_int_equal(fm_track_add_phoneme(s.track, 0.0, 0.5, id_of("AA"), 1.0f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s.track, 2.0, "smile", 1.0f, NULL), FM_OK);
    fm_track_info info;
    memset(&info, 0xAB, sizeof info);
    info.struct_size = offsetof(fm_track_info, end_time);
    assert_int_equal(fm_track_get_info(s.track, &info), FM_OK);
    assert_int_equal(info.struct_size, offsetof(fm_track_info, end_time));
    assert_int_equal(info.phoneme_count, 1);
    assert_int_equal(info.key_count, 1);
    assert_int_equal(info.arkit_frame_count, 0);
    assert_ptr_equal(info.phonemes, s.ph);
    assert_ptr_equal(info.expressions, s.f.set);
    const unsigned char *tail = (const unsigned char *)&info + offsetof(fm_track_info, end_time);
    for (size_t k = 0; k < sizeof info.end_time; k++)
        assert_int_equal(tail[k], 0xAB);
    info.struct_size = sizeof info;
    assert_int_equal(fm_track_get_info(s.track, &info), FM_OK);
    assert_near(info.end_time, 2.0, 0.0); /* the key, later than the phoneme */
    info.struct_size = 3;
    assert_int_equal(fm_track_get_info(s.track, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_get_info(s.track, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_track_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    close_speech(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(window_is_flat_mid_segment_and_falls_to_zero_at_its_reach),
        cmocka_unit_test(a_lone_vowel_reaches_its_viseme_less_the_rest_share),
        cmocka_unit_test(neighbours_blend_by_their_dominance_at_the_boundary),
        cmocka_unit_test(lips_close_at_every_bilabial_centre_and_open_at_every_vowel),
        cmocka_unit_test(bilabial_closure_wins_over_a_smile_and_over_surprise),
        cmocka_unit_test(the_lower_lip_meets_the_upper_teeth_at_f_and_v),
        cmocka_unit_test(lips_round_at_uw_ow_and_w),
        cmocka_unit_test(jaw_opening_follows_vowel_openness),
        cmocka_unit_test(output_is_continuous_and_per_frame_change_is_bounded),
        cmocka_unit_test(evaluation_is_deterministic_and_keeps_no_state),
        cmocka_unit_test(streamed_output_is_final_once_the_lookahead_is_pushed),
        cmocka_unit_test(silence_returns_to_rest_and_presence_falls),
        cmocka_unit_test(expression_keys_ease_from_one_to_the_next),
        cmocka_unit_test(a_track_without_expressions_takes_no_keys),
        cmocka_unit_test(speech_takes_only_the_muscles_it_owns),
        cmocka_unit_test(bad_speech_input_leaves_the_face_unchanged),
        cmocka_unit_test(phonemes_must_come_in_time_order_with_sane_values),
        cmocka_unit_test(pushing_within_capacity_never_allocates),
        cmocka_unit_test(track_creation_checks_its_description),
        cmocka_unit_test(keys_alone_set_the_end_time_and_refuse_a_nan_time),
        cmocka_unit_test(silent_speech_holds_the_mouth_exactly_at_rest),
        cmocka_unit_test(forgetting_everything_keeps_the_time_order),
        cmocka_unit_test(the_model_constants_are_the_manuals),
        cmocka_unit_test(the_s_of_sue_is_rounded_and_that_of_see_spread),
        cmocka_unit_test(presence_moves_an_overdriven_muscle_in_proportion),
        cmocka_unit_test(keys_on_an_expression_added_later_need_room_that_may_fail),
        cmocka_unit_test(a_key_that_cannot_grow_the_track_changes_nothing),
        cmocka_unit_test(a_null_desc_gives_an_empty_track_without_expressions),
        cmocka_unit_test(fields_past_a_truncated_struct_size_take_their_defaults),
        cmocka_unit_test(a_larger_struct_size_is_read_when_its_tail_is_zero_and_refused_otherwise),
        cmocka_unit_test(track_info_writes_no_further_than_its_struct_size),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
