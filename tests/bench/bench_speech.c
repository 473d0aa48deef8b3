/* bench_speech: what speech costs per frame on the built-in face (detail 2, additive).
 *
 * A track of 30 s of speech (a phoneme sentence repeated, durations as a synthesizer gives
 * them), with a smile held under it, evaluated at 60 frames a second. Per frame it times, each
 * as the median over --runs passes of the 1800 frames (and the fastest pass):
 *   - track: fm_track_evaluate alone (the coarticulated action unit values at t);
 *   - set_track: fm_face_set_track (the same, plus the expression keys and the face's mixing);
 *   - evaluate: fm_face_evaluate of the posed face into a 12-byte-stride buffer;
 * and, as baselines measured in the same run, fm_face_set_expressions (the face's mixing
 * without speech) and fm_face_set_action_units with all 56 values.
 *
 * A program that prints figures, not a test: it never fails on timing. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "facemuscle/facemuscle.h"

#include "bench_sentence.h"
#include "bench_timer.h"

static volatile double sink;

typedef struct timing {
    double median_ns, min_ns;
} timing;

enum { FRAMES = 1800, FPS = 60 };

typedef void (*frame_fn)(void *ctx, int frame);

/* Times `runs` passes of every frame; per-frame figures net of nothing (the clock is read once
 * per pass, so its cost is spread over 1800 frames). */
static timing time_frames(frame_fn fn, void *ctx, int runs)
{
    double *pass = malloc(sizeof(double) * (size_t)runs);
    if (!pass)
        exit(1);
    for (int f = 0; f < FRAMES; f++) /* warm-up */
        fn(ctx, f);
    for (int r = 0; r < runs; r++) {
        uint64_t t0 = now_ns();
        for (int f = 0; f < FRAMES; f++)
            fn(ctx, f);
        pass[r] = (double)(now_ns() - t0) / FRAMES;
    }
    timing t = {median(pass, (uint32_t)runs), pass[0]};
    free(pass);
    return t;
}

typedef struct bench {
    fm_track *track;
    fm_face *face;
    uint32_t units, expressions;
    float *values, *weights, *positions;
} bench;

static void do_track(void *ctx, int frame)
{
    bench *b = ctx;
    float presence;
    fm_track_evaluate(b->track, (double)frame / FPS, b->values, b->units, &presence);
    sink += b->values[0] + presence;
}

static void do_set_track(void *ctx, int frame)
{
    bench *b = ctx;
    fm_face_set_track(b->face, b->track, (double)frame / FPS, NULL);
}

static void do_evaluate(void *ctx, int frame)
{
    bench *b = ctx;
    fm_face_set_track(b->face, b->track, (double)frame / FPS, NULL);
    fm_face_evaluate(b->face, b->positions, 12);
    sink += b->positions[3 * (uint32_t)frame % 300];
}

static void do_set_expressions(void *ctx, int frame)
{
    bench *b = ctx;
    b->weights[0] = (float)(frame % 100) * 0.01f;
    fm_face_set_expressions(b->face, b->weights, b->expressions, NULL);
}

static void do_set_action_units(void *ctx, int frame)
{
    bench *b = ctx;
    b->values[0] = (float)(frame % 100) * 0.01f;
    fm_face_set_action_units(b->face, b->values, b->units, NULL);
}

static int fail(const char *what, const fm_error *err)
{
    fprintf(stderr, "bench_speech: %s: %s\n", what, err->message);
    return 1;
}

int main(int argc, char **argv)
{
    int runs = 21;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--runs") == 0 && i + 1 < argc) {
            runs = atoi(argv[++i]);
        } else {
            fprintf(stderr, "usage: bench_speech [--runs N]\n");
            return 2;
        }
    }
    if (runs < 1)
        runs = 1;
    bench b;
    memset(&b, 0, sizeof b);
    fm_error err;
    /* The ready face: detail 2, additive, with its own expressions and visemes. */
    if (fm_face_create(NULL, &b.face, &err) != FM_OK)
        return fail("face", &err);
    fm_face_info info = {.struct_size = sizeof info};
    fm_face_get_info(b.face, &info);
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = info.expressions;
    td.phoneme_capacity = 1024;
    if (fm_track_create(info.phonemes, &td, &b.track, &err) != FM_OK)
        return fail("track", &err);
    double t = 0.0;
    if (fill_with_sentence(b.track, FRAMES / (double)FPS, 0.6f, &t, &err) != FM_OK)
        return fail("sentence", &err);
    fm_track_info track_info = {.struct_size = sizeof track_info};
    fm_track_get_info(b.track, &track_info);
    b.units = info.action_unit_count;
    b.expressions = info.expression_count;
    uint32_t n = info.vertex_count;
    b.values = calloc(b.units, sizeof(float));
    b.weights = calloc(b.expressions, sizeof(float));
    b.positions = malloc(sizeof(float) * 3 * n);
    if (!b.values || !b.weights || !b.positions)
        return 1;
    printf("bench_speech: built-in face detail 2 (%u vertices, %u action units), %u phonemes "
           "over %.1f s, a smile key, %d frames at %d fps, median of %d passes\n",
           (unsigned)n, (unsigned)b.units, (unsigned)track_info.phoneme_count, t, FRAMES, FPS,
           runs);
    static const struct {
        const char *name;
        frame_fn fn;
    } rows[] = {
        {"fm_track_evaluate", do_track},
        {"fm_face_set_track", do_set_track},
        {"fm_face_set_track + fm_face_evaluate", do_evaluate},
        {"baseline: fm_face_set_expressions (12)", do_set_expressions},
        {"baseline: fm_face_set_action_units (56)", do_set_action_units},
    };
    printf("  %-42s %12s %12s\n", "per frame", "median us", "fastest us");
    for (size_t i = 0; i < sizeof rows / sizeof rows[0]; i++) {
        timing tm = time_frames(rows[i].fn, &b, runs);
        printf("  %-42s %12.3f %12.3f\n", rows[i].name, tm.median_ns / 1e3, tm.min_ns / 1e3);
    }
    printf("  (clock read: %.0f ns per pass of %d frames)\n", timer_overhead_ns(), FRAMES);
    free(b.values);
    free(b.weights);
    free(b.positions);
    fm_track_destroy(b.track); /* before the face, whose visemes and expressions it uses */
    fm_face_destroy(b.face);
    return sink == 12345.678 ? 3 : 0;
}
