/* fm-engine: libfacemuscle inside a game engine's frame loop.
 *
 * One rig and one expression set, built once, drive a crowd of faces. Each face writes into
 * its own interleaved vertex buffer (position, normal, uv: 32 bytes a vertex), as an engine
 * would upload it. Worker threads, started once and woken every tick, each own a share of the
 * faces: they set that share's inputs, evaluate it and compute its normals. The main thread
 * runs a fixed-timestep loop at 60 Hz of simulated time.
 *
 * Everything the library allocates goes through a counting allocator (64-byte aligned, behind
 * a mutex), so the program can show what setup costs and that the frame loop allocates nothing.
 * As a baseline, a second crowd of the same size, over the same rig, is driven identically on
 * the main thread alone, in one-second blocks alternating with the threaded crowd's, and the
 * two crowds' buffers are compared bit for bit at the end.
 *
 * usage: fm-engine [--frames N] [--faces N] [--threads N] [--detail 1..3]
 *   --frames N    ticks to simulate (default 600: 10 s at 60 Hz)
 *   --faces N     face instances sharing the rig (default 100)
 *   --threads N   worker threads (default 2)
 *   --detail N    detail of the built-in face, 1..3 (default 2)
 * Exit status: 0 on success, 1 on a failure, 2 on bad usage. */
#define _POSIX_C_SOURCE 200809L

#include <facemuscle/facemuscle.h>

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define TICK_HZ 60
#define MAX_THREADS 64
#define MAX_FACES 100000u
#define MAX_FRAMES 1000000u
#define BREAKDOWN_TICKS 60u
#define PI 3.14159265358979323846

/* The engine's vertex: 32 bytes, positions and normals written by the library, uvs by us. */
typedef struct vertex {
    float position[3];
    float normal[3];
    float uv[2];
} vertex;
typedef char vertex_is_32_bytes[sizeof(vertex) == 32 ? 1 : -1];

/* ---------------------------------------------------------------------------------------------
 * A counting allocator. The library calls it from whichever thread creates or destroys an
 * object, so it takes a lock; it is never called during evaluation, which this program checks. */

typedef struct alloc_counts {
    uint64_t allocs, frees, bytes, live_bytes;
} alloc_counts;

typedef struct counting_allocator {
    pthread_mutex_t lock;
    alloc_counts counts;
} counting_allocator;

static void *counting_alloc(void *user, size_t size, size_t alignment)
{
    counting_allocator *c = user;
    void *p = NULL;
    /* The library asks for at most 64; we always give whole cache lines. */
    if (alignment < 64)
        alignment = 64;
    if (posix_memalign(&p, alignment, size ? size : 1) != 0)
        return NULL;
    pthread_mutex_lock(&c->lock);
    c->counts.allocs++;
    c->counts.bytes += size;
    c->counts.live_bytes += size;
    pthread_mutex_unlock(&c->lock);
    return p;
}

static void counting_free(void *user, void *ptr, size_t size)
{
    counting_allocator *c = user;
    if (!ptr)
        return;
    free(ptr);
    pthread_mutex_lock(&c->lock);
    c->counts.frees++;
    c->counts.live_bytes -= size; /* the library passes the size it asked for */
    pthread_mutex_unlock(&c->lock);
}

static alloc_counts counts_now(counting_allocator *c)
{
    pthread_mutex_lock(&c->lock);
    alloc_counts n = c->counts;
    pthread_mutex_unlock(&c->lock);
    return n;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* ---------------------------------------------------------------------------------------------
 * The scene: the shared rig, and per face its instance, its animation and its buffers. */

enum { SMILE, SURPRISE, FROWN, MOODS };
static const char *const MOOD_NAMES[MOODS] = {"smile", "surprise", "frown"};

/* How one character moves: read-only once set up, shared by both crowds. */
typedef struct character {
    double mood_rate, mood_phase, intensity; /* cycles through the moods */
    double blink_period, blink_offset;       /* seconds */
} character;

/* One face instance and what only its owning thread touches. */
typedef struct instance {
    fm_face *face;
    vertex *vertices; /* the face's own vertex buffer */
    float *weights;   /* one per expression of the set; only the moods' slots change */
    float *units;     /* one per action unit of the rig; only AU45's slot changes */
} instance;

/* Two crowds over the one rig: the threaded one, split among the workers, and the baseline,
 * driven by the main thread alone with the same inputs. */
enum { THREADED, BASELINE, CROWDS };

typedef struct scene {
    const fm_mesh *mesh;
    uint32_t vertex_count;
    uint32_t expression_count, unit_count;
    uint32_t mood_index[MOODS]; /* expression indices, found once by name at setup */
    uint32_t blink_index;       /* the index of AU45 in the rig */
    uint32_t face_count;        /* per crowd */
    character *characters;
    instance *crowds[CROWDS];
} scene;

/* Per-face variety from the face's number alone, so every run animates the same way. */
static double hash01(uint32_t i, uint32_t salt)
{
    uint32_t h = i * 2654435761u ^ salt * 2246822519u;
    h ^= h >> 15;
    h *= 2246822519u;
    h ^= h >> 13;
    return (double)(h & 0xffffff) / (double)0x1000000;
}

/* Sets one face's inputs for simulated time `time`: the moods fade into one another (at most
 * two at once), and a blink (AU45) comes every few seconds. No name lookups: the slots of the
 * weight and unit arrays were found at setup, and the bulk setters take whole arrays. */
static fm_result set_inputs(const scene *s, const character *c, instance *f, double time,
                            fm_error *err)
{
    double cycle = time * c->mood_rate + c->mood_phase;
    for (int k = 0; k < MOODS; k++) {
        double w = cos(2.0 * PI * (cycle - k / (double)MOODS));
        f->weights[s->mood_index[k]] = (float)(w > 0.0 ? w * w * c->intensity : 0.0);
    }
    double b = fmod(time + c->blink_offset, c->blink_period), blink_seconds = 0.25;
    f->units[s->blink_index] = (float)(b < blink_seconds ? sin(PI * b / blink_seconds) : 0.0);

    fm_result r = fm_face_set_expressions(f->face, f->weights, s->expression_count, err);
    if (r == FM_OK)
        r = fm_face_set_action_units(f->face, f->units, s->unit_count, err);
    return r;
}

/* Positions straight into the interleaved buffer, then normals of that pose into the same
 * buffer at the normal's offset (allowed: the two fields do not overlap). */
static fm_result pose(const scene *s, const instance *f)
{
    vertex *v = f->vertices;
    fm_result r = fm_face_evaluate(f->face, v[0].position, sizeof(vertex));
    if (r == FM_OK)
        r = fm_mesh_compute_normals(s->mesh, v[0].position, sizeof(vertex), v[0].normal,
                                    sizeof(vertex));
    return r;
}

/* One tick of faces [begin, end) of one crowd. Only the thread that owns these faces calls
 * this for them: a face's setters must not overlap any other use of that face. */
static fm_result tick_faces(const scene *s, int crowd, uint32_t begin, uint32_t end, double time,
                            fm_error *err)
{
    for (uint32_t i = begin; i < end; i++) {
        instance *f = &s->crowds[crowd][i];
        fm_result r = set_inputs(s, &s->characters[i], f, time, err);
        if (r == FM_OK)
            r = pose(s, f);
        if (r != FM_OK)
            return r;
    }
    return FM_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Worker threads: persistent, woken once per tick by the main thread, each owning a fixed,
 * contiguous share of the threaded crowd. */

struct pool;

typedef struct worker {
    pthread_t thread;
    struct pool *pool;
    uint32_t begin, end; /* the faces this worker owns */
    fm_result status;    /* the first failure, if any; read by the main thread after a tick */
    fm_error err;        /* each concurrent call gets its own */
} worker;

typedef struct pool {
    pthread_mutex_t lock;
    pthread_cond_t go, done;
    uint64_t tick; /* bumped by the main thread to start a tick */
    uint32_t busy; /* workers still working on the current tick */
    int quit;
    double time; /* simulated time of the current tick */
    const scene *scene;
    uint32_t count;
    worker workers[MAX_THREADS];
} pool;

static void *worker_main(void *arg)
{
    worker *w = arg;
    pool *p = w->pool;
    uint64_t seen = 0;
    for (;;) {
        pthread_mutex_lock(&p->lock);
        while (p->tick == seen && !p->quit)
            pthread_cond_wait(&p->go, &p->lock);
        if (p->quit) {
            pthread_mutex_unlock(&p->lock);
            return NULL;
        }
        seen = p->tick;
        double time = p->time;
        pthread_mutex_unlock(&p->lock);

        if (w->status == FM_OK)
            w->status = tick_faces(p->scene, THREADED, w->begin, w->end, time, &w->err);

        pthread_mutex_lock(&p->lock);
        if (--p->busy == 0)
            pthread_cond_signal(&p->done);
        pthread_mutex_unlock(&p->lock);
    }
}

/* Runs one tick on every worker and waits until all are done. */
static void pool_tick(pool *p, double time)
{
    pthread_mutex_lock(&p->lock);
    p->time = time;
    p->busy = p->count;
    p->tick++;
    pthread_cond_broadcast(&p->go);
    while (p->busy > 0)
        pthread_cond_wait(&p->done, &p->lock);
    pthread_mutex_unlock(&p->lock);
}

/* The first failure of any worker, FM_OK if none. */
static fm_result pool_status(const pool *p, fm_error *err)
{
    for (uint32_t i = 0; i < p->count; i++)
        if (p->workers[i].status != FM_OK) {
            *err = p->workers[i].err;
            return p->workers[i].status;
        }
    return FM_OK;
}

static void pool_stop(pool *p)
{
    pthread_mutex_lock(&p->lock);
    p->quit = 1;
    pthread_cond_broadcast(&p->go);
    pthread_mutex_unlock(&p->lock);
    for (uint32_t i = 0; i < p->count; i++)
        pthread_join(p->workers[i].thread, NULL);
    pthread_cond_destroy(&p->done);
    pthread_cond_destroy(&p->go);
    pthread_mutex_destroy(&p->lock);
}

/* Starts `threads` workers, each owning a contiguous share of the threaded crowd. */
static int pool_start(pool *p, const scene *s, uint32_t threads)
{
    memset(p, 0, sizeof *p);
    p->scene = s;
    if (pthread_mutex_init(&p->lock, NULL) != 0)
        return -1;
    if (pthread_cond_init(&p->go, NULL) != 0) {
        pthread_mutex_destroy(&p->lock);
        return -1;
    }
    if (pthread_cond_init(&p->done, NULL) != 0) {
        pthread_cond_destroy(&p->go);
        pthread_mutex_destroy(&p->lock);
        return -1;
    }
    for (uint32_t i = 0; i < threads; i++) {
        worker *w = &p->workers[i];
        w->pool = p;
        w->begin = (uint32_t)((uint64_t)s->face_count * i / threads);
        w->end = (uint32_t)((uint64_t)s->face_count * (i + 1) / threads);
        w->status = FM_OK;
        if (pthread_create(&w->thread, NULL, worker_main, w) != 0) {
            pool_stop(p); /* joins the ones already running */
            return -1;
        }
        p->count = i + 1;
    }
    return 0;
}

/* ---------------------------------------------------------------------------------------------
 * The frame loop. A game calls its tick from an accumulator loop
 * (while (accumulated >= 1/60 s) { tick(); accumulated -= 1/60 s; }) and renders in between;
 * here simulated time advances by exactly one tick per iteration without waiting, so each
 * measured tick is the pure cost of animating every face once.
 *
 * Every tick is run twice, once for each crowd: on the main thread alone for the baseline, on
 * the workers for the threaded crowd. The two alternate in blocks of one simulated second, so a
 * busy neighbour on the machine slows both rather than skewing the comparison, while the
 * workers stay awake through a block as they would in a busy engine (a worker woken from a
 * long sleep can take far longer to start than its share of a tick lasts: the first tick of
 * each threaded block shows that cost, in the max). */
static fm_result run_ticks(const scene *s, pool *p, uint32_t frames, double *baseline_ms,
                           double *threaded_ms, fm_error *err)
{
    const double dt = 1.0 / TICK_HZ;
    for (uint32_t start = 0; start < frames; start += TICK_HZ) {
        uint32_t stop = frames - start < TICK_HZ ? frames : start + TICK_HZ;
        for (uint32_t frame = start; frame < stop; frame++) {
            double t0 = now_seconds();
            fm_result r = tick_faces(s, BASELINE, 0, s->face_count, frame * dt, err);
            if (r != FM_OK)
                return r;
            baseline_ms[frame] = (now_seconds() - t0) * 1e3;
        }
        for (uint32_t frame = start; frame < stop; frame++) {
            double t0 = now_seconds();
            pool_tick(p, frame * dt);
            threaded_ms[frame] = (now_seconds() - t0) * 1e3;
            fm_result r = pool_status(p, err);
            if (r != FM_OK)
                return r;
        }
    }
    return FM_OK;
}

/* Where one face's time goes, on the calling thread: inputs, evaluation, normals (us). Uses
 * the baseline crowd, which the main thread owns. */
static fm_result breakdown(const scene *s, uint32_t frames, double out_us[3], fm_error *err)
{
    double sum[3] = {0, 0, 0};
    for (uint32_t frame = 0; frame < frames; frame++) {
        double time = frame * (1.0 / TICK_HZ);
        for (uint32_t i = 0; i < s->face_count; i++) {
            instance *f = &s->crowds[BASELINE][i];
            vertex *v = f->vertices;
            double t0 = now_seconds();
            fm_result r = set_inputs(s, &s->characters[i], f, time, err);
            double t1 = now_seconds();
            if (r == FM_OK)
                r = fm_face_evaluate(f->face, v[0].position, sizeof(vertex));
            double t2 = now_seconds();
            if (r == FM_OK)
                r = fm_mesh_compute_normals(s->mesh, v[0].position, sizeof(vertex), v[0].normal,
                                            sizeof(vertex));
            double t3 = now_seconds();
            if (r != FM_OK)
                return r;
            sum[0] += t1 - t0;
            sum[1] += t2 - t1;
            sum[2] += t3 - t2;
        }
    }
    for (int k = 0; k < 3; k++)
        out_us[k] = sum[k] * 1e6 / ((double)frames * s->face_count);
    return FM_OK;
}

static int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

typedef struct frame_stats {
    double median, p95, max;
} frame_stats;

/* Sorts the frame times in place. */
static frame_stats stats_of(double *ms, uint32_t n)
{
    qsort(ms, n, sizeof *ms, compare_doubles);
    frame_stats st;
    st.median = n % 2 ? ms[n / 2] : 0.5 * (ms[n / 2 - 1] + ms[n / 2]);
    uint32_t k = (uint32_t)ceil(0.95 * n);
    st.p95 = ms[k > 0 ? k - 1 : 0];
    st.max = ms[n - 1];
    return st;
}

/* FNV-1a over every byte of one crowd's vertex buffers. */
static uint64_t checksum(const scene *s, int crowd)
{
    uint64_t h = 14695981039346656037u;
    size_t n = (size_t)s->vertex_count * sizeof(vertex);
    for (uint32_t i = 0; i < s->face_count; i++) {
        const unsigned char *b = (const unsigned char *)s->crowds[crowd][i].vertices;
        for (size_t k = 0; k < n; k++)
            h = (h ^ b[k]) * 1099511628211u;
    }
    return h;
}

/* ---------------------------------------------------------------------------------------------
 * Setup helpers. */

/* One uv per vertex, from the mesh's per-corner uvs: each vertex takes the uv of the first
 * corner that uses it. A vertex whose corners disagree sits on a uv seam; an engine buffer then
 * needs one copy of it per distinct uv, filled from the evaluated vertex by a remap after
 * fm_face_evaluate, since the library writes vertex i at slot i only. Returns the number of
 * such vertices (the built-in face has none: the two copies of a lip or lid vertex are separate
 * mesh vertices already, and the eyeballs have vertices of their own), or UINT32_MAX when out
 * of memory. Vertices that no polygon uses, or a mesh without uvs, get (0, 0). */
static uint32_t vertex_uvs(const fm_mesh *mesh, float *uv)
{
    fm_mesh_info info = {.struct_size = sizeof info};
    fm_mesh_get_info(mesh, &info);
    uint32_t n = info.vertex_count, corners = info.index_count;
    const uint32_t *index = info.indices;
    const float *corner_uv = info.corner_uvs;
    memset(uv, 0, (size_t)n * 2 * sizeof(float));
    if (!corner_uv)
        return 0;
    unsigned char *state = calloc(n, 1); /* 0 unseen, 1 seen, 2 seen with another uv */
    if (!state)
        return UINT32_MAX;
    uint32_t seams = 0;
    for (uint32_t c = 0; c < corners; c++) {
        uint32_t v = index[c];
        const float *cu = corner_uv + 2 * (size_t)c;
        if (state[v] == 0) {
            uv[2 * v] = cu[0];
            uv[2 * v + 1] = cu[1];
            state[v] = 1;
        } else if (state[v] == 1 && (uv[2 * v] != cu[0] || uv[2 * v + 1] != cu[1])) {
            state[v] = 2;
            seams++;
        }
    }
    free(state);
    return seams;
}

static void *aligned_calloc(size_t size)
{
    void *p = NULL;
    if (posix_memalign(&p, 64, size ? size : 1) != 0)
        return NULL;
    memset(p, 0, size ? size : 1);
    return p;
}

/* One face of a crowd: the library's instance (through the counting allocator) and our own
 * memory for its buffer and inputs, each on its own cache lines. */
static fm_result instance_create(const scene *s, const fm_rig *rig,
                                 const fm_expressions *expressions, const fm_allocator *allocator,
                                 const float *uv, instance *f, fm_error *err)
{
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = rig; /* shared, referenced: every face of both crowds animates this one rig */
    fd.expressions = expressions;
    fd.allocator = allocator;
    fm_result r = fm_face_create(&fd, &f->face, err);
    if (r != FM_OK)
        return r;
    f->vertices = aligned_calloc((size_t)s->vertex_count * sizeof(vertex));
    f->weights = aligned_calloc((size_t)(s->expression_count + s->unit_count) * sizeof(float));
    if (!f->vertices || !f->weights)
        return FM_ERR_OUT_OF_MEMORY; /* the caller's cleanup frees what was made */
    f->units = f->weights + s->expression_count;
    for (uint32_t v = 0; v < s->vertex_count; v++) /* uvs never change: filled once */
        memcpy(f->vertices[v].uv, uv + 2 * (size_t)v, sizeof f->vertices[v].uv);
    return FM_OK;
}

static void instance_destroy(instance *f)
{
    fm_face_destroy(f->face);
    free(f->vertices);
    free(f->weights);
}

typedef struct options {
    uint32_t frames, faces, threads, detail;
} options;

static const char HELP[] =
    "usage: fm-engine [--frames N] [--faces N] [--threads N] [--detail 1..3]\n"
    "Animates N faces sharing one rig in a 60 Hz fixed-timestep loop, on worker threads, into\n"
    "32-byte interleaved vertex buffers, and prints tick times against one thread.\n"
    "  --frames N    ticks to simulate, 1..1000000 (default 600)\n"
    "  --faces N     face instances, 1..100000 (default 100)\n"
    "  --threads N   worker threads, 1..64 (default 2)\n"
    "  --detail N    detail of the built-in face, 1..3 (default 2)\n";

static int parse_uint(const char *text, uint32_t lo, uint32_t hi, uint32_t *out)
{
    char *end;
    errno = 0;
    unsigned long v = text ? strtoul(text, &end, 10) : 0;
    if (!text || errno || end == text || *end || text[0] == '-' || v < lo || v > hi)
        return -1;
    *out = (uint32_t)v;
    return 0;
}

static int parse_options(int argc, char **argv, options *o)
{
    o->frames = 600;
    o->faces = 100;
    o->threads = 2;
    o->detail = 2;
    for (int i = 1; i < argc; i += 2) { /* every option takes a value */
        const char *a = argv[i], *value = i + 1 < argc ? argv[i + 1] : NULL;
        uint32_t *slot = NULL, lo = 1, hi = 0;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(HELP, stdout);
            exit(0);
        } else if (strcmp(a, "--frames") == 0) {
            slot = &o->frames, hi = MAX_FRAMES;
        } else if (strcmp(a, "--faces") == 0) {
            slot = &o->faces, hi = MAX_FACES;
        } else if (strcmp(a, "--threads") == 0) {
            slot = &o->threads, hi = MAX_THREADS;
        } else if (strcmp(a, "--detail") == 0) {
            slot = &o->detail, hi = 3;
        } else {
            fprintf(stderr, "fm-engine: unknown option '%s'\n%s", a, HELP);
            return -1;
        }
        if (parse_uint(value, lo, hi, slot) != 0) {
            fprintf(stderr, "fm-engine: %s takes a whole number in %u..%u (got '%s')\n%s", a,
                    (unsigned)lo, (unsigned)hi, value ? value : "", HELP);
            return -1;
        }
    }
    return 0;
}

static void print_delta(const char *what, alloc_counts before, alloc_counts after)
{
    printf("  %-34s %6llu allocations %10llu bytes\n", what,
           (unsigned long long)(after.allocs - before.allocs),
           (unsigned long long)(after.bytes - before.bytes));
}

/* Milliseconds per tick, and the median tick's wall time per face in microseconds. */
static void print_stats(const char *what, frame_stats st, uint32_t faces)
{
    printf("  %-18s %8.3f %8.3f %8.3f %10.2f\n", what, st.median, st.p95, st.max,
           st.median * 1e3 / faces);
}

int main(int argc, char **argv)
{
    options o;
    if (parse_options(argc, argv, &o) != 0)
        return 2;
    if (o.threads > o.faces)
        o.threads = o.faces; /* no idle workers */

    int status = 1;
    counting_allocator counter;
    memset(&counter, 0, sizeof counter);
    if (pthread_mutex_init(&counter.lock, NULL) != 0)
        return 1;
    fm_allocator allocator = {&counter, counting_alloc, counting_free};

    fm_rig *rig = NULL;
    fm_expressions *expressions = NULL;
    scene s;
    memset(&s, 0, sizeof s);
    float *uv = NULL;
    double *tick_ms[CROWDS] = {NULL, NULL};
    pool workers;
    int pool_running = 0;
    fm_error err;
    err.message[0] = '\0';
    fm_result r = FM_OK;

    /* Setup: everything the library allocates happens here, through the counter. */
    alloc_counts c0 = counts_now(&counter);
    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    rd.detail = o.detail;
    rd.allocator = &allocator; /* the rig's mesh and muscle layer use it too */
    if ((r = fm_rig_create_default(&rd, &rig, &err)) != FM_OK)
        goto done;
    alloc_counts c1 = counts_now(&counter);
    fm_expressions_desc ed;
    fm_expressions_desc_default(&ed); /* the built-in expressions */
    ed.allocator = &allocator;
    if ((r = fm_expressions_create(rig, &ed, &expressions, &err)) != FM_OK)
        goto done;
    alloc_counts c2 = counts_now(&counter);

    fm_rig_info rig_info = {.struct_size = sizeof rig_info};
    fm_mesh_info mesh_info = {.struct_size = sizeof mesh_info};
    fm_muscles_info muscles_info = {.struct_size = sizeof muscles_info};
    fm_expressions_info expressions_info = {.struct_size = sizeof expressions_info};
    fm_rig_get_info(rig, &rig_info);
    fm_mesh_get_info(rig_info.mesh, &mesh_info);
    fm_muscles_get_info(rig_info.muscles, &muscles_info);
    fm_expressions_get_info(expressions, &expressions_info);
    s.mesh = rig_info.mesh;
    s.vertex_count = mesh_info.vertex_count;
    s.expression_count = expressions_info.expression_count;
    s.unit_count = rig_info.action_unit_count;
    s.face_count = o.faces;
    /* The inputs this program drives, by index from here on (lookups return a code only). */
    for (int k = 0; k < MOODS; k++)
        if ((r = fm_expressions_find(expressions, MOOD_NAMES[k], &s.mood_index[k])) != FM_OK) {
            snprintf(err.message, sizeof err.message, "no expression '%s'", MOOD_NAMES[k]);
            goto done;
        }
    if ((r = fm_rig_find_action_unit(rig, "AU45", &s.blink_index)) != FM_OK) {
        snprintf(err.message, sizeof err.message, "no action unit 'AU45'");
        goto done;
    }

    s.characters = calloc(o.faces, sizeof *s.characters);
    for (int c = 0; c < CROWDS; c++)
        s.crowds[c] = calloc(o.faces, sizeof *s.crowds[c]);
    uv = malloc((size_t)s.vertex_count * 2 * sizeof(float));
    tick_ms[THREADED] = malloc((size_t)o.frames * sizeof(double));
    tick_ms[BASELINE] = malloc((size_t)o.frames * sizeof(double));
    if (!s.characters || !s.crowds[THREADED] || !s.crowds[BASELINE] || !uv || !tick_ms[THREADED] ||
        !tick_ms[BASELINE]) {
        r = FM_ERR_OUT_OF_MEMORY;
        goto done;
    }
    uint32_t seams = vertex_uvs(s.mesh, uv);
    if (seams == UINT32_MAX) {
        r = FM_ERR_OUT_OF_MEMORY;
        goto done;
    }
    for (uint32_t i = 0; i < o.faces; i++) {
        character *c = &s.characters[i];
        c->mood_rate = 0.08 + 0.12 * hash01(i, 1);
        c->mood_phase = hash01(i, 2);
        c->intensity = 0.6 + 0.4 * hash01(i, 3);
        c->blink_period = 2.5 + 3.0 * hash01(i, 4);
        c->blink_offset = c->blink_period * hash01(i, 5);
    }

    alloc_counts before_faces[CROWDS], after_faces[CROWDS];
    for (int c = 0; c < CROWDS; c++) {
        before_faces[c] = counts_now(&counter);
        for (uint32_t i = 0; i < o.faces; i++)
            if ((r = instance_create(&s, rig, expressions, &allocator, uv, &s.crowds[c][i],
                                     &err)) != FM_OK)
                goto done;
        after_faces[c] = counts_now(&counter);
    }

    if (pool_start(&workers, &s, o.threads) != 0) {
        fprintf(stderr, "fm-engine: cannot start %u worker threads\n", (unsigned)o.threads);
        goto done;
    }
    pool_running = 1;

    size_t buffer_bytes = (size_t)s.vertex_count * sizeof(vertex);
    printf("fm-engine: libfacemuscle %s, %u faces sharing one rig, %u ticks at %d Hz on %u "
           "worker thread%s\n",
           fm_version_string(), (unsigned)o.faces, (unsigned)o.frames, TICK_HZ, (unsigned)o.threads,
           o.threads == 1 ? "" : "s");
    printf("rig: built-in face detail %u, %u vertices, %u polygons, %u muscles (%llu "
           "muscle-vertex pairs),\n     %u action units, %u expressions\n",
           (unsigned)o.detail, (unsigned)s.vertex_count, (unsigned)mesh_info.polygon_count,
           (unsigned)muscles_info.muscle_count, (unsigned long long)muscles_info.pair_count,
           (unsigned)s.unit_count, (unsigned)s.expression_count);
    printf("vertex buffers: %zu-byte vertices (position, normal, uv), %zu bytes per face\n",
           sizeof(vertex), buffer_bytes);
    printf("uvs: one per vertex from the mesh's corner uvs; %u vertices on a uv seam%s\n",
           (unsigned)seams, seams ? " (they would need splitting)" : " (nothing to split)");
    printf("library allocations at setup (counting allocator, 64-byte aligned):\n");
    print_delta("rig (with its mesh and muscles)", c0, c1);
    print_delta("expression set", c1, c2);
    char what[80];
    snprintf(what, sizeof what, "%u faces (threaded crowd)", (unsigned)o.faces);
    print_delta(what, before_faces[THREADED], after_faces[THREADED]);
    snprintf(what, sizeof what, "%u faces (baseline crowd)", (unsigned)o.faces);
    print_delta(what, before_faces[BASELINE], after_faces[BASELINE]);
    printf("  per face: %.1f allocations, %.0f bytes\n",
           (double)(after_faces[THREADED].allocs - before_faces[THREADED].allocs) / o.faces,
           (double)(after_faces[THREADED].bytes - before_faces[THREADED].bytes) / o.faces);
    printf("inputs per tick: smile, surprise, frown and AU45 (blink) by index, bulk setters\n");

    /* Where a face's time goes (this also warms the caches for the timed loop). */
    double split_us[3];
    uint32_t split_ticks = o.frames < BREAKDOWN_TICKS ? o.frames : BREAKDOWN_TICKS;
    if ((r = breakdown(&s, split_ticks, split_us, &err)) != FM_OK)
        goto done;

    /* The frame loop. The library must not allocate or free anything in it. */
    alloc_counts before_loop = counts_now(&counter);
    if ((r = run_ticks(&s, &workers, o.frames, tick_ms[BASELINE], tick_ms[THREADED], &err)) !=
        FM_OK)
        goto done;
    alloc_counts after_loop = counts_now(&counter);

    frame_stats single = stats_of(tick_ms[BASELINE], o.frames);
    frame_stats threaded = stats_of(tick_ms[THREADED], o.frames);
    printf("tick times over %u ticks, each run for both crowds (budget at %d Hz: %.2f ms):\n",
           (unsigned)o.frames, TICK_HZ, 1e3 / TICK_HZ);
    printf("  %-18s %8s %8s %8s %10s\n", "ms per tick", "median", "p95", "max", "us/face");
    print_stats("1 thread (main)", single, o.faces);
    snprintf(what, sizeof what, "%u worker thread%s", (unsigned)o.threads,
             o.threads == 1 ? "" : "s");
    print_stats(what, threaded, o.faces);
    printf("  speed-up (median): %.2fx; %.1f%% of the tick budget used\n",
           single.median / threaded.median, threaded.median * TICK_HZ / 10.0);
    printf("one face, one tick, one thread (mean of %u ticks): inputs %.2f us, evaluate %.2f us, "
           "normals %.2f us\n",
           (unsigned)split_ticks, split_us[0], split_us[1], split_us[2]);

    uint64_t loop_allocs = after_loop.allocs - before_loop.allocs;
    uint64_t loop_frees = after_loop.frees - before_loop.frees;
    printf("library allocations during the frame loop: %llu (%llu bytes), frees: %llu\n",
           (unsigned long long)loop_allocs,
           (unsigned long long)(after_loop.bytes - before_loop.bytes),
           (unsigned long long)loop_frees);

    uint64_t h_single = checksum(&s, BASELINE), h_threaded = checksum(&s, THREADED);
    uint32_t differ = 0;
    for (uint32_t i = 0; i < o.faces; i++)
        differ += memcmp(s.crowds[BASELINE][i].vertices, s.crowds[THREADED][i].vertices,
                         buffer_bytes) != 0;
    printf("checksum of the final buffers: %016llx (1 thread), %016llx (%u thread%s): %s\n",
           (unsigned long long)h_single, (unsigned long long)h_threaded, (unsigned)o.threads,
           o.threads == 1 ? "" : "s", differ ? "DIFFERENT" : "identical bit for bit");
    if (differ)
        fprintf(stderr, "fm-engine: %u faces differ between the crowds\n", (unsigned)differ);
    status = (loop_allocs == 0 && loop_frees == 0 && differ == 0) ? 0 : 1;

done:
    if (r != FM_OK)
        fprintf(stderr, "fm-engine: %s\n", err.message[0] ? err.message : fm_result_string(r));
    if (pool_running)
        pool_stop(&workers);
    /* Faces first, then the expression set, then the rig: each refers to the next. */
    for (int c = 0; c < CROWDS; c++)
        if (s.crowds[c])
            for (uint32_t i = 0; i < o.faces; i++)
                instance_destroy(&s.crowds[c][i]);
    fm_expressions_destroy(expressions);
    fm_rig_destroy(rig);
    for (int c = 0; c < CROWDS; c++) {
        free(s.crowds[c]);
        free(tick_ms[c]);
    }
    free(s.characters);
    free(uv);

    alloc_counts end = counts_now(&counter);
    if (end.allocs != end.frees || end.live_bytes != 0) {
        fprintf(stderr, "fm-engine: %llu library allocations (%llu bytes) not freed\n",
                (unsigned long long)(end.allocs - end.frees), (unsigned long long)end.live_bytes);
        status = 1;
    } else if (status == 0) {
        printf("shutdown: all %llu library allocations freed, 0 bytes live\n",
               (unsigned long long)end.allocs);
    }
    pthread_mutex_destroy(&counter.lock);
    return status;
}
