/* Threads over shared objects, as an engine uses them: one rig and expression set shared by
 * many faces, each face driven and evaluated on its own thread from one shared speech track,
 * while other threads read that track (queries and evaluation) and read tracks of their own
 * from a file and from memory. Every result must be bit for bit what one thread computes
 * alone. CI also runs this suite under ThreadSanitizer, which sees the races a result hides. */
#include <pthread.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

enum { SPEAKERS = 4, READERS = 2, FRAMES = 6, ROUNDS = 20 };

/* What every thread shares: read only while the threads run. */
typedef struct shared {
    fm_test_fixture f;
    fm_phonemes *ph;
    fm_track *track; /* track_bob.tsv with expression keys */
    uint32_t units, expressions, phoneme_count;
    double times[FRAMES];
    float *want_units;    /* FRAMES x units: fm_track_evaluate, single-threaded */
    float want_presence[FRAMES];
    float *want_weights;  /* FRAMES x expressions: fm_track_evaluate_expressions */
    char path[512];       /* track_bob.tsv */
    char *json;           /* rhubarb_bob.json's text, parsed from memory */
    size_t json_size;
    uint32_t file_phonemes, json_phonemes; /* what each reads into an empty track */
} shared;

/* One thread's work and what it found; the main thread asserts (cmocka is not thread-safe). */
typedef struct worker {
    const shared *s;
    int index;
    fm_face *face;        /* speakers only: a face of their own over the shared rig */
    float *want_pos;      /* speakers: FRAMES x 3 n, single-threaded */
    float *pos, *values, *weights;
    fm_result result;     /* the first failure, FM_OK when none */
    int mismatches;
    pthread_barrier_t *start; /* every thread waits there, so that their work overlaps */
} worker;

/* Starts one thread per worker at once (behind the barrier) and joins them all. */
static void run_all(worker *workers, int count, void *(*speaker)(void *), int speakers,
                    void *(*reader)(void *))
{
    pthread_t threads[SPEAKERS + READERS];
    pthread_barrier_t start;
    assert_true(count <= SPEAKERS + READERS);
    assert_int_equal(pthread_barrier_init(&start, NULL, (unsigned)count), 0);
    for (int i = 0; i < count; i++) {
        workers[i].start = &start;
        assert_int_equal(pthread_create(&threads[i], NULL, i < speakers ? speaker : reader,
                                        &workers[i]),
                         0);
    }
    for (int i = 0; i < count; i++)
        assert_int_equal(pthread_join(threads[i], NULL), 0);
    pthread_barrier_destroy(&start);
}

static void read_file(const char *path, char **text, size_t *size)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    assert_int_equal(fseek(f, 0, SEEK_END), 0);
    long n = ftell(f);
    assert_true(n > 0);
    rewind(f);
    *text = malloc((size_t)n);
    assert_non_null(*text);
    assert_int_equal(fread(*text, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *size = (size_t)n;
}

static void open_shared(shared *s)
{
    fm_test_fixture_open(&s->f, 0, FM_COMBINE_ADDITIVE, FM_TEST_EXPRESSIONS);
    fm_error err;
    fm_phonemes_desc pd;
    fm_phonemes_desc_default(&pd);
    if (fm_phonemes_create(s->f.rig, &pd, &s->ph, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = s->f.set;
    if (fm_track_create(s->ph, &td, &s->track, &err) != FM_OK)
        fail_msg("%s", err.message);
    snprintf(s->path, sizeof s->path, "%s/track_bob.tsv", FM_TEST_DATA_DIR);
    if (fm_track_load(s->track, s->path, FM_TRACK_FORMAT_TSV, &err) != FM_OK)
        fail_msg("%s", err.message);
    s->file_phonemes = fm_test_track_info(s->track).phoneme_count;
    assert_true(s->file_phonemes > 0);
    /* Keys too, so that fm_face_set_track writes expression weights. */
    assert_int_equal(fm_track_add_expression_key(s->track, 0.0, "smile", 0.0f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s->track, 0.5, "smile", 0.8f, NULL), FM_OK);
    assert_int_equal(fm_track_add_expression_key(s->track, 0.2, "frown", 0.3f, NULL), FM_OK);
    s->phoneme_count = fm_test_track_info(s->track).phoneme_count;
    s->units = fm_test_rig_info(s->f.rig).action_unit_count;
    s->expressions = fm_test_expressions_info(s->f.set).expression_count;
    double end = fm_test_track_info(s->track).end_time;
    s->want_units = calloc((size_t)FRAMES * s->units, sizeof(float));
    s->want_weights = calloc((size_t)FRAMES * s->expressions, sizeof(float));
    assert_non_null(s->want_units);
    assert_non_null(s->want_weights);
    for (int k = 0; k < FRAMES; k++) {
        s->times[k] = end * (k + 0.5) / FRAMES;
        assert_int_equal(fm_track_evaluate(s->track, s->times[k], s->want_units + k * s->units,
                                           s->units, &s->want_presence[k]),
                         FM_OK);
        assert_int_equal(fm_track_evaluate_expressions(s->track, s->times[k],
                                                       s->want_weights + k * s->expressions,
                                                       s->expressions),
                         FM_OK);
    }
    char json_path[512];
    snprintf(json_path, sizeof json_path, "%s/rhubarb_bob.json", FM_TEST_DATA_DIR);
    read_file(json_path, &s->json, &s->json_size);
    fm_track *t;
    assert_int_equal(fm_track_create(s->ph, NULL, &t, NULL), FM_OK);
    assert_int_equal(fm_track_parse(t, s->json, s->json_size, "bob.json",
                                    FM_TRACK_FORMAT_RHUBARB_JSON, NULL),
                     FM_OK);
    s->json_phonemes = fm_test_track_info(t).phoneme_count;
    assert_true(s->json_phonemes > 0);
    fm_track_destroy(t);
}

static void close_shared(shared *s)
{
    free(s->json);
    free(s->want_units);
    free(s->want_weights);
    fm_track_destroy(s->track);
    fm_phonemes_destroy(s->ph);
    fm_test_fixture_close(&s->f);
}

/* Speaker k's own pose beside the speech: an expression and, for some, a blink. */
static fm_result pose(fm_face *face, int k)
{
    static const char *const names[SPEAKERS] = {"surprise", "sadness", "fear", "smirk"};
    fm_result r = fm_face_set_expression(face, names[k], 0.3f + 0.1f * (float)k, NULL);
    if (r == FM_OK && k % 2)
        r = fm_face_set_action_unit(face, "AU45L", 0.5f, NULL);
    return r;
}

/* One frame of speaker w: the track at frame k into its face, then the face's positions. */
static fm_result speak(worker *w, int k, float *out)
{
    fm_result r = fm_face_set_track(w->face, w->s->track, w->s->times[k], NULL);
    return r == FM_OK ? fm_face_evaluate(w->face, out, 12) : r;
}

static void note(worker *w, fm_result r)
{
    if (r != FM_OK && w->result == FM_OK)
        w->result = r;
}

static void *run_speaker(void *arg)
{
    worker *w = arg;
    size_t frame = (size_t)3 * w->s->f.n;
    pthread_barrier_wait(w->start);
    for (int round = 0; round < ROUNDS && w->result == FM_OK; round++) {
        for (int k = 0; k < FRAMES && w->result == FM_OK; k++) {
            note(w, speak(w, k, w->pos));
            if (memcmp(w->pos, w->want_pos + k * frame, sizeof(float) * frame) != 0)
                w->mismatches++;
        }
    }
    return NULL;
}

/* A reader evaluates and queries the shared track, and reads tracks of its own: the test file
 * through fm_track_load and the Rhubarb JSON text through fm_track_parse. */
static void *run_reader(void *arg)
{
    worker *w = arg;
    const shared *s = w->s;
    pthread_barrier_wait(w->start);
    for (int round = 0; round < ROUNDS && w->result == FM_OK; round++) {
        for (int k = 0; k < FRAMES; k++) {
            float presence = -1.0f;
            note(w, fm_track_evaluate(s->track, s->times[k], w->values, s->units, &presence));
            memcpy(w->weights, s->want_weights + k * s->expressions,
                   sizeof(float) * s->expressions);
            note(w, fm_track_evaluate_expressions(s->track, s->times[k], w->weights,
                                                  s->expressions));
            if (memcmp(w->values, s->want_units + k * s->units, sizeof(float) * s->units) ||
                memcmp(w->weights, s->want_weights + k * s->expressions,
                       sizeof(float) * s->expressions) ||
                memcmp(&presence, &s->want_presence[k], sizeof presence))
                w->mismatches++;
        }
        fm_track_info info = {.struct_size = sizeof info};
        note(w, fm_track_get_info(s->track, &info));
        if (info.phoneme_count != s->phoneme_count || info.expressions != s->f.set)
            w->mismatches++;
        for (uint32_t i = 0; i < info.phoneme_count; i++) {
            fm_timed_phoneme p;
            note(w, fm_track_get_phoneme(s->track, i, &p));
            if (!(p.end > p.start))
                w->mismatches++;
        }
        fm_track *own = NULL;
        note(w, fm_track_create(s->ph, NULL, &own, NULL));
        if (own) {
            note(w, fm_track_load(own, s->path, FM_TRACK_FORMAT_TSV, NULL));
            fm_track_info got = {.struct_size = sizeof got};
            note(w, fm_track_get_info(own, &got));
            if (got.phoneme_count != s->file_phonemes)
                w->mismatches++;
            fm_track_clear(own);
            note(w, fm_track_parse(own, s->json, s->json_size, "bob.json",
                                   FM_TRACK_FORMAT_RHUBARB_JSON, NULL));
            note(w, fm_track_get_info(own, &got));
            if (got.phoneme_count != s->json_phonemes)
                w->mismatches++;
            fm_track_destroy(own);
        }
    }
    return NULL;
}

static void faces_speak_one_track_on_threads_while_others_read_tracks(void **state)
{
    (void)state;
    FM_REQUIRE_THREADS();
    static shared s;
    open_shared(&s);
    size_t frame = (size_t)3 * s.f.n;
    worker workers[SPEAKERS + READERS];
    memset(workers, 0, sizeof workers);
    for (int i = 0; i < SPEAKERS + READERS; i++) {
        worker *w = &workers[i];
        w->s = &s;
        w->index = i;
        w->result = FM_OK;
        w->pos = malloc(sizeof(float) * frame);
        w->values = malloc(sizeof(float) * s.units);
        w->weights = malloc(sizeof(float) * s.expressions);
        assert_non_null(w->pos);
        assert_non_null(w->values);
        assert_non_null(w->weights);
        if (i >= SPEAKERS)
            continue;
        /* Each speaker's frames, computed first on this thread alone. */
        w->face = fm_test_face(s.f.rig, s.f.set, NULL);
        assert_int_equal(pose(w->face, i), FM_OK);
        w->want_pos = malloc(sizeof(float) * frame * FRAMES);
        assert_non_null(w->want_pos);
        for (int k = 0; k < FRAMES; k++)
            assert_int_equal(speak(w, k, w->want_pos + k * frame), FM_OK);
        /* Speech moves the mouth, so a frame that ignored the track would show. */
        assert_memory_not_equal(w->want_pos, w->want_pos + 2 * frame, sizeof(float) * frame);
    }
    run_all(workers, SPEAKERS + READERS, run_speaker, SPEAKERS, run_reader);
    for (int i = 0; i < SPEAKERS + READERS; i++) {
        worker *w = &workers[i];
        if (w->result != FM_OK || w->mismatches)
            fail_msg("%s %d: %s, %d mismatches", i < SPEAKERS ? "speaker" : "reader", i,
                     fm_result_string(w->result), w->mismatches);
        free(w->pos);
        free(w->values);
        free(w->weights);
        free(w->want_pos);
        fm_face_destroy(w->face);
    }
    /* The shared track is as it was. */
    assert_int_equal(fm_test_track_info(s.track).phoneme_count, s.phoneme_count);
    close_shared(&s);
}

/* Faces created and destroyed on several threads at once over one rig, each evaluating
 * its own pose: creation reads the rig and the set, and must not write them. */
static void *run_lifecycle(void *arg)
{
    worker *w = arg;
    const shared *s = w->s;
    pthread_barrier_wait(w->start);
    for (int round = 0; round < ROUNDS && w->result == FM_OK; round++) {
        fm_face_desc d;
        fm_face_desc_default(&d);
        d.rig = s->f.rig;
        d.expressions = s->f.set;
        fm_face *face = NULL;
        note(w, fm_face_create(&d, &face, NULL));
        if (!face)
            break;
        note(w, pose(face, w->index));
        note(w, fm_face_evaluate(face, w->pos, 12));
        if (memcmp(w->pos, w->want_pos, sizeof(float) * 3 * s->f.n) != 0)
            w->mismatches++;
        fm_face_destroy(face);
    }
    return NULL;
}

static void faces_are_created_and_destroyed_on_threads_over_one_rig(void **state)
{
    (void)state;
    FM_REQUIRE_THREADS();
    static shared s;
    open_shared(&s);
    size_t frame = (size_t)3 * s.f.n;
    worker workers[SPEAKERS];
    memset(workers, 0, sizeof workers);
    for (int i = 0; i < SPEAKERS; i++) {
        worker *w = &workers[i];
        w->s = &s;
        w->index = i;
        w->result = FM_OK;
        w->pos = malloc(sizeof(float) * frame);
        w->want_pos = malloc(sizeof(float) * frame);
        assert_non_null(w->pos);
        assert_non_null(w->want_pos);
        fm_face *face = fm_test_face(s.f.rig, s.f.set, NULL);
        assert_int_equal(pose(face, i), FM_OK);
        assert_int_equal(fm_face_evaluate(face, w->want_pos, 12), FM_OK);
        fm_face_destroy(face);
    }
    run_all(workers, SPEAKERS, run_lifecycle, SPEAKERS, NULL);
    for (int i = 0; i < SPEAKERS; i++) {
        worker *w = &workers[i];
        if (w->result != FM_OK || w->mismatches)
            fail_msg("thread %d: %s, %d mismatches", i, fm_result_string(w->result),
                     w->mismatches);
        free(w->pos);
        free(w->want_pos);
    }
    close_shared(&s);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(faces_speak_one_track_on_threads_while_others_read_tracks),
        cmocka_unit_test(faces_are_created_and_destroyed_on_threads_over_one_rig),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
