/* The crowd case (bench_crowd, and a case of bench_evaluate): how many speaking faces with
 * normals one core animates at 60 Hz.
 *
 * N faces (--faces, default 256) share one default rig, its expression set and its viseme
 * table, at detail 1 and 2. Each face has its own expression weights (a mix of two of the
 * built-in expressions) and its own time in one shared speech track (10 s of a sentence
 * repeated, with a smile key; face i runs i / N of the track ahead of face 0). A frame of one
 * face is fm_face_set_track at its time, then its positions and unit normals into its own
 * interleaved vertex buffer of 32 bytes a vertex (xyz, normal, uv: the uv slots untouched),
 * by fm_face_evaluate_normals ("combined"), by fm_face_update_normals from the face's previous
 * frame in the same buffer ("incremental": each face keeps the activations of its last frame)
 * and, as a baseline in the same run, fm_face_evaluate followed by fm_mesh_compute_normals
 * ("separate").
 *
 * On 1 and on 2 threads (pthreads, each thread a contiguous slice of the faces, no locks or
 * barriers inside a frame), every thread times each frame of its slice; face_ns is that time
 * over the slice's face count, the core time of one face's frame, speech and normals
 * included. The figures are the median and fastest over every (thread, frame) sample of
 * --runs passes of --frames frames, after one untimed pass. faces_per_core_60hz =
 * (1 s / 60) / face_ns_median; faces_60hz = that times the threads.
 *
 * It also reports what a face and a track cost in memory: a counting allocator given in the
 * face's (and the track's) descriptor adds up what each allocates, at creation (a face never
 * allocates afterwards, unless expressions are added to its set).
 *
 * As a floor, it also times a memset of every face's buffer (what writing the frames' bytes
 * alone costs at this crowd's size) and reports it per face.
 *
 * Figures, not a test: it never fails on timing. */
#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "facemuscle/facemuscle.h"

#include "bench_sentence.h"
#include "bench_json.h"
#include "bench_timer.h"
#include "crowd.h"

#define FPS 60
#define TRACK_SECONDS 10.0
#define VERTEX_FLOATS 8u /* 32 bytes: position, normal, uv */
#define MAX_THREADS 2

/* How a face's frame computes its normals. */
enum { COMBINED, SEPARATE, INCREMENTAL, NORMALS_WAYS };
static const char *const normals_way[NORMALS_WAYS] = {"combined", "separate", "incremental"};

static volatile double sink;

/* ---- a counting allocator ------------------------------------------------------------------ */

typedef struct counter {
    size_t bytes;       /* live */
    size_t allocations; /* live */
} counter;

static void *count_alloc(void *user, size_t size, size_t alignment)
{
    counter *c = user;
    void *p = NULL;
    if (alignment < sizeof(void *))
        alignment = sizeof(void *);
    if (posix_memalign(&p, alignment, size ? size : 1) != 0)
        return NULL;
    c->bytes += size;
    c->allocations++;
    return p;
}

static void count_free(void *user, void *ptr, size_t size)
{
    counter *c = user;
    if (!ptr)
        return;
    c->bytes -= size;
    c->allocations--;
    free(ptr);
}

/* ---- the speech ------------------------------------------------------------------------------ */

/* Fills the track with the sentence until TRACK_SECONDS; *out_length gets its end. */
static fm_result fill_track(fm_track *track, double *out_length, fm_error *err)
{
    return fill_with_sentence(track, TRACK_SECONDS, 0.5f, out_length, err);
}

/* ---- one crowd ------------------------------------------------------------------------------- */

typedef struct crowd {
    uint32_t detail, vertices, count;
    fm_rig *rig;
    fm_expressions *expressions;
    fm_phonemes *phonemes;
    fm_track *track;
    const fm_mesh *mesh;
    double length; /* of the track, in seconds */
    fm_face **faces;
    double *offset; /* per face: its time ahead of frame time */
    float *buffers; /* per face: vertices x VERTEX_FLOATS */
    uint32_t muscles;
    float *previous; /* per face: the activations its buffer holds (the incremental way) */
    counter face_bytes, track_bytes;
    size_t bytes_per_face, allocations_per_face;
    size_t bytes_per_track, allocations_per_track;
} crowd;

static void crowd_destroy(crowd *c)
{
    for (uint32_t i = 0; c->faces && i < c->count; i++)
        fm_face_destroy(c->faces[i]);
    free(c->faces);
    free(c->offset);
    free(c->buffers);
    free(c->previous);
    fm_track_destroy(c->track);
    fm_phonemes_destroy(c->phonemes);
    fm_expressions_destroy(c->expressions);
    fm_rig_destroy(c->rig);
    memset(c, 0, sizeof *c);
}

static int fail(const char *what, const fm_error *err)
{
    fprintf(stderr, "crowd: %s: %s\n", what,
            err->message[0] ? err->message : fm_result_string(err->code));
    return 1;
}

/* Returns 0, or 1 after printing an error. */
static int crowd_build(crowd *c, uint32_t detail, uint32_t count)
{
    fm_error err;
    memset(c, 0, sizeof *c);
    c->detail = detail;
    c->count = count;
    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    rd.detail = detail;
    if (fm_rig_create_default(&rd, &c->rig, &err) != FM_OK)
        return fail("fm_rig_create_default", &err);
    if (fm_expressions_create(c->rig, NULL, &c->expressions, &err) != FM_OK)
        return fail("fm_expressions_create", &err);
    if (fm_phonemes_create(c->rig, NULL, &c->phonemes, &err) != FM_OK)
        return fail("fm_phonemes_create", &err);
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_get_info(c->rig, &ri);
    c->vertices = ri.vertex_count;
    c->muscles = ri.muscle_count;
    c->mesh = ri.mesh;

    /* The shared track, at the default capacity, through the counting allocator. */
    fm_allocator track_allocator = {&c->track_bytes, count_alloc, count_free};
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.expressions = c->expressions;
    td.allocator = &track_allocator;
    if (fm_track_create(c->phonemes, &td, &c->track, &err) != FM_OK)
        return fail("fm_track_create", &err);
    c->bytes_per_track = c->track_bytes.bytes;
    c->allocations_per_track = c->track_bytes.allocations;
    if (fill_track(c->track, &c->length, &err) != FM_OK)
        return fail("the sentence", &err);

    c->faces = calloc(count, sizeof *c->faces);
    c->offset = malloc(count * sizeof *c->offset);
    c->previous = malloc((size_t)count * (c->muscles ? c->muscles : 1) * sizeof *c->previous);
    size_t floats = (size_t)count * c->vertices * VERTEX_FLOATS;
    if (posix_memalign((void **)&c->buffers, 64, floats * sizeof(float)) != 0)
        c->buffers = NULL;
    if (!c->faces || !c->offset || !c->buffers || !c->previous) {
        fprintf(stderr, "crowd: out of memory\n");
        return 1;
    }
    memset(c->buffers, 0, floats * sizeof(float));

    fm_allocator face_allocator = {&c->face_bytes, count_alloc, count_free};
    fm_expressions_info ei = {.struct_size = sizeof ei};
    fm_expressions_get_info(c->expressions, &ei);
    float *weights = calloc(ei.expression_count + 1, sizeof *weights);
    if (!weights) {
        fprintf(stderr, "crowd: out of memory\n");
        return 1;
    }
    for (uint32_t i = 0; i < count; i++) {
        fm_face_desc fd;
        fm_face_desc_default(&fd);
        fd.rig = c->rig;
        fd.expressions = c->expressions;
        fd.allocator = &face_allocator;
        size_t before = c->face_bytes.bytes, allocations = c->face_bytes.allocations;
        if (fm_face_create(&fd, &c->faces[i], &err) != FM_OK) {
            free(weights);
            return fail("fm_face_create", &err);
        }
        if (i == 0) {
            c->bytes_per_face = c->face_bytes.bytes - before;
            c->allocations_per_face = c->face_bytes.allocations - allocations;
        }
        /* Two expressions of its own, at weights of its own. */
        memset(weights, 0, ei.expression_count * sizeof *weights);
        uint32_t seed = i * 2654435761u + 12345u;
        weights[seed % ei.expression_count] = 0.2f + 0.6f * (float)((seed >> 8) % 100) / 100.0f;
        weights[(seed >> 16) % ei.expression_count] += 0.3f;
        for (uint32_t e = 0; e < ei.expression_count; e++)
            weights[e] = weights[e] > 1.0f ? 1.0f : weights[e];
        if (fm_face_set_expressions(c->faces[i], weights, ei.expression_count, &err) != FM_OK) {
            free(weights);
            return fail("fm_face_set_expressions", &err);
        }
        c->offset[i] = c->length * (double)i / (double)count;
    }
    free(weights);
    return 0;
}

/* ---- the timed frames ------------------------------------------------------------------------ */

typedef struct worker {
    const crowd *c;
    uint32_t begin, end; /* faces of this thread */
    uint32_t frames, runs;
    int way;               /* COMBINED, SEPARATE or INCREMENTAL */
    pthread_barrier_t *barrier;
    double *samples;       /* runs x frames: ns per face */
    int failed;
    double trace;
} worker;

static float *buffer_of(const crowd *c, uint32_t i)
{
    return c->buffers + (size_t)i * c->vertices * VERTEX_FLOATS;
}

static int face_frame(const crowd *c, uint32_t i, double time, int way)
{
    fm_face *face = c->faces[i];
    float *buffer = buffer_of(c, i), *previous = c->previous + (size_t)i * c->muscles;
    double t = fmod(time + c->offset[i], c->length);
    if (fm_face_set_track(face, c->track, t, NULL) != FM_OK)
        return 1;
    switch (way) {
    case SEPARATE:
        return fm_face_evaluate(face, buffer, 32) != FM_OK ||
               fm_mesh_compute_normals(c->mesh, buffer, 32, buffer + 3, 32) != FM_OK;
    case INCREMENTAL:
        return fm_face_update_normals(face, previous, c->muscles, buffer, 32, buffer + 3, 32) !=
                   FM_OK ||
               fm_face_get_activations(face, previous, c->muscles) != FM_OK;
    default: return fm_face_evaluate_normals(face, buffer, 32, buffer + 3, 32) != FM_OK;
    }
}

/* Makes every face's buffer and previous activations agree (for the incremental way). */
static int crowd_prime(const crowd *c)
{
    for (uint32_t i = 0; i < c->count; i++)
        if (fm_face_evaluate_normals(c->faces[i], buffer_of(c, i), 32, buffer_of(c, i) + 3, 32) !=
                FM_OK ||
            fm_face_get_activations(c->faces[i], c->previous + (size_t)i * c->muscles,
                                    c->muscles) != FM_OK)
            return 1;
    return 0;
}

static void *work(void *arg)
{
    worker *w = arg;
    const crowd *c = w->c;
    uint32_t faces = w->end - w->begin;
    for (uint32_t run = 0; run <= w->runs; run++) { /* run 0: the untimed warm-up pass */
        pthread_barrier_wait(w->barrier);
        for (uint32_t f = 0; f < w->frames; f++) {
            double time = (double)(run * w->frames + f) / FPS;
            uint64_t t0 = now_ns();
            for (uint32_t i = w->begin; i < w->end; i++)
                if (face_frame(c, i, time, w->way) != 0)
                    w->failed = 1;
            uint64_t t1 = now_ns();
            if (run > 0 && faces > 0)
                w->samples[(size_t)(run - 1) * w->frames + f] = (double)(t1 - t0) / faces;
            const float *probe = c->buffers + (size_t)w->begin * c->vertices * VERTEX_FLOATS;
            w->trace += probe[(f % c->vertices) * VERTEX_FLOATS + 4];
        }
    }
    return NULL;
}

/* Returns 0, or 1 after printing an error. */
static int crowd_measure(const crowd *c, uint32_t threads, int way, const crowd_options *opt,
                         crowd_row *row)
{
    worker w[MAX_THREADS];
    pthread_t id[MAX_THREADS];
    pthread_barrier_t barrier;
    size_t per = (size_t)opt->runs * opt->frames;
    double *all = malloc(per * threads * sizeof *all);
    int status = 1;
    if (crowd_prime(c) != 0) {
        fprintf(stderr, "crowd: a face's frame failed\n");
        free(all);
        return 1;
    }
    if (!all || pthread_barrier_init(&barrier, NULL, threads) != 0) {
        fprintf(stderr, "crowd: out of memory\n");
        free(all);
        return 1;
    }
    uint32_t started = 0;
    for (uint32_t k = 0; k < threads; k++) {
        memset(&w[k], 0, sizeof w[k]);
        w[k].c = c;
        w[k].begin = (uint32_t)((uint64_t)c->count * k / threads);
        w[k].end = (uint32_t)((uint64_t)c->count * (k + 1) / threads);
        w[k].frames = opt->frames;
        w[k].runs = opt->runs;
        w[k].way = way;
        w[k].barrier = &barrier;
        w[k].samples = all + per * k;
    }
    for (uint32_t k = 1; k < threads; k++) {
        if (pthread_create(&id[k], NULL, work, &w[k]) != 0) {
            fprintf(stderr, "crowd: pthread_create: %s\n", strerror(errno));
            /* A thread missing from the barrier would hang the others: stop here. */
            exit(1);
        }
        started++;
    }
    work(&w[0]);
    for (uint32_t k = 1; k <= started; k++)
        pthread_join(id[k], NULL);
    pthread_barrier_destroy(&barrier);
    for (uint32_t k = 0; k < threads; k++) {
        sink += w[k].trace;
        if (w[k].failed) {
            fprintf(stderr, "crowd: a face's frame failed\n");
            goto done;
        }
    }
    row->detail = c->detail;
    row->threads = threads;
    row->faces = c->count;
    row->vertices = c->vertices;
    row->normals = normals_way[way];
    row->face_ns_median = median(all, (uint32_t)(per * threads));
    row->face_ns_min = all[0];
    row->faces_per_core_60hz = 1e9 / FPS / row->face_ns_median;
    row->faces_60hz = row->faces_per_core_60hz * threads;
    row->bytes_per_face = c->bytes_per_face;
    row->allocations_per_face = c->allocations_per_face;
    status = 0;
done:
    free(all);
    return status;
}

/* Largest difference in position or normal between buffers a and b. */
static double largest_difference(const crowd *c, const float *a, const float *b)
{
    double m = 0.0;
    for (uint32_t v = 0; v < c->vertices; v++)
        for (int k = 0; k < 6; k++) {
            double d = fabs((double)a[v * VERTEX_FLOATS + k] - b[v * VERTEX_FLOATS + k]);
            m = d > m || d != d ? d : m;
        }
    return m;
}

/* Largest difference of the separate and the incremental ways (from the frame before) from the
 * combined one, on face 0 at one time. */
static double normals_difference(const crowd *c)
{
    size_t floats = (size_t)c->vertices * VERTEX_FLOATS;
    float *a = malloc(floats * sizeof *a), *b = malloc(floats * sizeof *b);
    float *before = malloc((c->muscles ? c->muscles : 1) * sizeof *before);
    fm_face *face = c->faces[0];
    double m = NAN;
    if (a && b && before && fm_face_set_track(face, c->track, 1.25 - 1.0 / FPS, NULL) == FM_OK &&
        fm_face_evaluate_normals(face, b, 32, b + 3, 32) == FM_OK &&
        fm_face_get_activations(face, before, c->muscles) == FM_OK &&
        fm_face_set_track(face, c->track, 1.25, NULL) == FM_OK &&
        fm_face_update_normals(face, before, c->muscles, b, 32, b + 3, 32) == FM_OK &&
        fm_face_evaluate_normals(face, a, 32, a + 3, 32) == FM_OK) {
        m = largest_difference(c, a, b);
        if (fm_face_evaluate(face, b, 32) == FM_OK &&
            fm_mesh_compute_normals(c->mesh, b, 32, b + 3, 32) == FM_OK) {
            double d = largest_difference(c, a, b);
            m = d > m || d != d ? d : m;
        } else {
            m = NAN;
        }
    }
    free(a);
    free(b);
    free(before);
    return m;
}

/* The time to write every face's buffer once (memset), per face: the bytes a frame writes at
 * the machine's write bandwidth, for this crowd's size (in cache or not). */
static double write_floor_ns(const crowd *c, const crowd_options *opt)
{
    size_t bytes = (size_t)c->count * c->vertices * VERTEX_FLOATS * sizeof(float);
    uint32_t n = opt->runs * 4 + 1;
    double *t = malloc(n * sizeof *t);
    if (!t)
        return NAN;
    for (uint32_t k = 0; k < n; k++) {
        uint64_t t0 = now_ns();
        memset(c->buffers, (int)(k & 1), bytes);
        uint64_t t1 = now_ns();
        t[k] = (double)(t1 - t0) / c->count;
        sink += c->buffers[k % (bytes / sizeof(float))];
    }
    double m = median(t, n);
    free(t);
    return m;
}

int crowd_run(const crowd_options *opt, crowd_report *out)
{
    static const uint32_t details[] = {1, 2};
    memset(out, 0, sizeof *out);
    for (int d = 0; d < 2; d++) {
        crowd c;
        if (crowd_build(&c, details[d], opt->faces) != 0) {
            crowd_destroy(&c);
            return 1;
        }
        out->bytes_per_track = c.bytes_per_track;
        out->allocations_per_track = c.allocations_per_track;
        out->normals_diff[d] = normals_difference(&c);
        out->write_ns_per_face[d] = write_floor_ns(&c, opt);
        for (uint32_t threads = 1; threads <= MAX_THREADS; threads++)
            for (int way = 0; way < NORMALS_WAYS; way++)
                if (crowd_measure(&c, threads, way, opt, &out->rows[out->row_count++]) != 0) {
                    crowd_destroy(&c);
                    return 1;
                }
        crowd_destroy(&c);
    }
    out->control = sink;
    return 0;
}

/* ---- output ---------------------------------------------------------------------------------- */

void crowd_print_json_case(const crowd_options *opt, const crowd_report *r)
{
    printf("{\"name\":\"crowd\",\"skipped\":false,\"description\":\"%u speaking faces with "
           "normals over one default rig, 32-byte vertices\",\"faces\":%u,\"frames\":%u,"
           "\"runs\":%u,\"bytes_per_track\":%zu,\"allocations_per_track\":%zu,",
           (unsigned)opt->faces, (unsigned)opt->faces, (unsigned)opt->frames,
           (unsigned)opt->runs, r->bytes_per_track, r->allocations_per_track);
    json_number("write_ns_per_face_detail_1", r->write_ns_per_face[0], ",");
    json_number("write_ns_per_face_detail_2", r->write_ns_per_face[1], ",");
    printf("\"results\":[");
    for (uint32_t k = 0; k < r->row_count; k++) {
        const crowd_row *w = &r->rows[k];
        printf("%s{\"variant\":\"library\",\"normals\":\"%s\",\"detail\":%u,\"threads\":%u,"
               "\"faces\":%u,\"vertices\":%u,\"stride\":32,\"bytes_per_face\":%zu,"
               "\"allocations_per_face\":%zu,",
               k ? "," : "", w->normals, (unsigned)w->detail, (unsigned)w->threads,
               (unsigned)w->faces, (unsigned)w->vertices, w->bytes_per_face,
               w->allocations_per_face);
        json_number("normals_max_diff", r->normals_diff[w->detail - 1], ",");
        json_number("face_ns_median", w->face_ns_median, ",");
        json_number("face_ns_min", w->face_ns_min, ",");
        json_number("faces_per_core_60hz", w->faces_per_core_60hz, ",");
        json_number("faces_60hz", w->faces_60hz, "}");
    }
    printf("]}");
}

void crowd_print_table(const crowd_options *opt, const crowd_report *r)
{
    printf("a crowd of %u speaking faces over one default rig, positions and normals into 32-byte\n"
           "vertices; median (fastest) over %u passes of %u frames per thread\n",
           (unsigned)opt->faces, (unsigned)opt->runs, (unsigned)opt->frames);
    printf("combined: fm_face_evaluate_normals; incremental: fm_face_update_normals from the "
           "previous frame;\nseparate: fm_face_evaluate + fm_mesh_compute_normals\n\n");
    printf("  %6s %8s %7s %-11s %12s %10s %16s %12s\n", "detail", "vertices", "threads",
           "normals", "face us", "(min)", "faces/core 60Hz", "faces 60Hz");
    for (uint32_t k = 0; k < r->row_count; k++) {
        const crowd_row *w = &r->rows[k];
        printf("  %6u %8u %7u %-11s %12.3f %10.3f %16.0f %12.0f\n", (unsigned)w->detail,
               (unsigned)w->vertices, (unsigned)w->threads, w->normals, w->face_ns_median / 1e3,
               w->face_ns_min / 1e3, w->faces_per_core_60hz, w->faces_60hz);
    }
    printf("\n  separate and incremental against combined, face 0 at t = 1.25 s: largest "
           "difference %.3g (detail 1), %.3g (detail 2)\n",
           r->normals_diff[0], r->normals_diff[1]);
    printf("  floor: a memset of every face's buffer takes %.3f us a face (detail 1), %.3f us "
           "(detail 2)\n",
           r->write_ns_per_face[0] / 1e3, r->write_ns_per_face[1] / 1e3);
    const crowd_row *last = &r->rows[r->row_count ? r->row_count - 1 : 0];
    printf("  memory: a face %zu bytes in %zu allocations (detail 1), %zu in %zu (detail 2); a "
           "track at the default capacity %zu bytes in %zu allocations\n",
           r->rows[0].bytes_per_face, r->rows[0].allocations_per_face, last->bytes_per_face,
           last->allocations_per_face, r->bytes_per_track, r->allocations_per_track);
}
