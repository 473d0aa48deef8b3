/* bench_solve: how well and how fast fm_solver_solve recovers a pose from positions.
 *
 * Three sections:
 *  1. arkit: each of ARKit's 52 shapes baked on the default rig (fm_face_set_arkit at weight 1,
 *     fm_face_evaluate) and solved back over every vertex, in ARKit space and in action unit
 *     space, at the default regularization and sparsity and with both 0: the fit error, the
 *     shape's solved weight or the units found, and a summary.
 *  2. mediapipe: the MediaPipe canonical mesh rigged from its landmarks (as `facemuscle rig
 *     MESH --landmarks mediapipe` does), a synthetic capture of known action unit values, each
 *     frame's 468 landmarks moved by a random similarity and Gaussian noise, solved frame by
 *     frame with FM_SOLVE_ALIGN (warm start from the previous frame): unit, fit and pose errors.
 *  3. speed: the median time of one solve and of fm_solver_create, beside one fm_face_evaluate
 *     of the same rig as a baseline to compare machines by.
 * Distances are over the rig's eye distance (fm_rig_report.scale). The random numbers come from
 * a seeded generator, so a build prints the same figures every run (times aside).
 *
 * A program that prints figures, not a test: it exits non-zero only when an API call fails. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "facemuscle/facemuscle.h"

#include "bench_timer.h"

#define DEFAULT_RUNS 101u
#define DEFAULT_FRAMES 300u
#define PATH_SIZE 4096
#define PI 3.14159265358979323846
#define MAX_UNITS 1024u
#define ARKIT_COUNT FM_ARKIT_SHAPE_COUNT
/* A shape whose largest vertex motion is below this share of the eye distance moves nothing. */
#define STILL 1e-6

typedef struct options {
    uint32_t runs;   /* timed solves per speed figure */
    uint32_t frames; /* frames of the synthetic capture */
    const char *facedata;
} options;

static volatile double sink; /* where timed results leave a trace, so that none is skipped */

/* ---- small helpers ------------------------------------------------------------------------ */

static int fail(const char *what, const fm_error *err)
{
    fprintf(stderr, "bench_solve: %s: %s\n", what,
            err->message[0] ? err->message : fm_result_string(err->code));
    return 1;
}

static int fail_code(const char *what, fm_result r)
{
    fprintf(stderr, "bench_solve: %s: %s\n", what, fm_result_string(r));
    return 1;
}

static float rig_scale(const fm_rig *rig)
{
    fm_rig_report rep = {.struct_size = sizeof rep};
    fm_rig_get_report(rig, &rep);
    return rep.scale;
}

static const char *unit_name(const fm_rig *rig, uint32_t index)
{
    fm_action_unit_desc d;
    fm_action_unit_desc_default(&d);
    return fm_rig_get_action_unit(rig, index, &d) == FM_OK ? d.name : "?";
}

/* A solver over `rig` in `space`; vertices NULL with count 0 means every vertex. */
static fm_result make_solver(const fm_rig *rig, int32_t space, uint32_t flags, uint32_t count,
                             const uint32_t *vertices, float factor, fm_solver **out,
                             fm_error *err)
{
    fm_solver_desc d;
    fm_solver_desc_default(&d);
    d.space = space;
    d.flags = flags;
    d.vertex_count = count;
    d.vertices = vertices;
    if (factor >= 0.0f)
        d.regularization = d.sparsity = factor;
    return fm_solver_create(rig, &d, out, err);
}

static uint32_t unknowns(const fm_solver *solver)
{
    fm_solver_info info = {.struct_size = sizeof info};
    fm_solver_get_info(solver, &info);
    return info.unknown_count;
}

/* Largest distance between two position arrays (12-byte stride), over n vertices. */
static double max_distance(const float *a, const float *b, uint32_t n)
{
    double m = 0.0;
    for (uint32_t i = 0; i < 3 * n; i += 3) {
        double dx = a[i] - b[i], dy = a[i + 1] - b[i + 1], dz = a[i + 2] - b[i + 2];
        double d = sqrt(dx * dx + dy * dy + dz * dz);
        m = d > m ? d : m;
    }
    return m;
}

/* The q-quantile (0..1) of v by the nearest rank; sorts v. */
static double quantile(double *v, uint32_t n, double q)
{
    if (n == 0)
        return NAN;
    qsort(v, n, sizeof *v, compare_doubles);
    uint32_t k = (uint32_t)ceil(q * n);
    return v[k > 0 ? k - 1 : 0];
}

static double mean_of(const double *v, uint32_t n)
{
    double s = 0.0;
    for (uint32_t i = 0; i < n; i++)
        s += v[i];
    return n > 0 ? s / n : NAN;
}

/* ---- a seeded generator (xorshift64*), so that the capture is the same on every run ------- */

typedef struct rng {
    uint64_t s;
} rng;

static double uniform(rng *r) /* [0, 1) */
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    return (double)((r->s * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

static double gaussian(rng *r) /* Box-Muller, unit variance */
{
    double u = 1.0 - uniform(r), v = uniform(r);
    return sqrt(-2.0 * log(u)) * cos(2.0 * PI * v);
}

/* A row-major rotation by `angle` radians about a random axis. */
static void random_rotation(rng *r, double angle, double R[9])
{
    double a[3], len;
    do {
        a[0] = gaussian(r);
        a[1] = gaussian(r);
        a[2] = gaussian(r);
        len = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    } while (len < 1e-6);
    for (int k = 0; k < 3; k++)
        a[k] /= len;
    double c = cos(angle), s = sin(angle), t = 1.0 - c;
    double x = a[0], y = a[1], z = a[2];
    double m[9] = {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
                   t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
                   t * x * z - s * y, t * y * z + s * x, t * z * z + c};
    memcpy(R, m, sizeof m);
}

/* The angle in degrees of the rotation taking B to A: acos((trace(A B^T) - 1) / 2). */
static double rotation_angle_deg(const float A[9], const double B[9])
{
    double trace = 0.0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            trace += A[3 * i + j] * B[3 * i + j];
    double c = 0.5 * (trace - 1.0);
    c = c > 1.0 ? 1.0 : c < -1.0 ? -1.0 : c;
    return acos(c) * 180.0 / PI;
}

/* ---- 1. the ARKit table on the default rig ------------------------------------------------ */

enum { CONFIGS = 4 };
static const char *const CONFIG_NAMES[CONFIGS] = {"ARKit, default factors", "ARKit, factors 0",
                                                  "AU, default factors", "AU, factors 0"};

/* The action unit values the table's terms give shape s on this rig (terms whose unit the rig
 * lacks are skipped, as the face skips them). */
static void table_units(const fm_rig *rig, const fm_arkit_shape *shape, float *units,
                        uint32_t count)
{
    memset(units, 0, count * sizeof *units);
    for (uint32_t t = 0; t < shape->term_count; t++) {
        uint32_t index;
        if (fm_rig_find_action_unit(rig, shape->terms[t].action_unit, &index) == FM_OK &&
            index < count)
            units[index] += shape->terms[t].value;
    }
}

/* The solver's objective E for ARKit weights w (52) against target, evaluated through the face:
 * sum_i |p_i(w) - t_i|^2 + S (r |w|^2 + 2 s sum |w|), every vertex of weight 1. */
static double arkit_objective(fm_face *face, const float *w, const float *target, float *scratch,
                              uint32_t n, double S, double r, double s)
{
    if (fm_face_set_arkit(face, w, ARKIT_COUNT, NULL) != FM_OK)
        return NAN;
    fm_face_evaluate(face, scratch, 12);
    double e = 0.0, l2 = 0.0, l1 = 0.0;
    for (uint32_t i = 0; i < 3 * n; i++) {
        double d = (double)scratch[i] - target[i];
        e += d * d;
    }
    for (uint32_t k = 0; k < ARKIT_COUNT; k++) {
        l2 += (double)w[k] * w[k];
        l1 += fabs(w[k]);
    }
    return e + S * (r * l2 + 2.0 * s * l1);
}

static void print_units_found(const fm_rig *rig, const float *values, uint32_t count)
{
    int any = 0;
    for (uint32_t k = 0; k < count; k++) {
        if (values[k] > 0.01f) {
            printf(" %s %.2f", unit_name(rig, k), values[k]);
            any = 1;
        }
    }
    if (!any)
        printf(" -");
}

static int section_arkit(void)
{
    int status = 1;
    fm_error err;
    fm_rig *rig = NULL;
    fm_face *face = NULL;
    fm_solver *solvers[CONFIGS] = {NULL};
    float *rest = NULL, *target = NULL, *values[CONFIGS] = {NULL}, *table = NULL;
    float *scratch = NULL;
    uint32_t worse = 0; /* default ARKit solves with a higher E than the one-shape answer */
    double worst_ratio = 0.0;
    double rel_max[CONFIGS][ARKIT_COUNT], rel_rms[CONFIGS][ARKIT_COUNT];
    uint32_t moving = 0, weight_ok[CONFIGS] = {0}, units_ok[CONFIGS] = {0};
    uint32_t still = 0, still_zero[CONFIGS] = {0};

    printf("== 1. ARKit table check: each shape baked on the default rig, solved back ==\n");
    if (fm_rig_create_default(NULL, &rig, &err) != FM_OK) {
        fail("fm_rig_create_default", &err);
        goto cleanup;
    }
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_get_info(rig, &ri);
    uint32_t n = ri.vertex_count;
    double scale = rig_scale(rig);
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = rig;
    if (fm_face_create(&fd, &face, &err) != FM_OK) {
        fail("fm_face_create", &err);
        goto cleanup;
    }
    rest = malloc((size_t)n * 12);
    target = malloc((size_t)n * 12);
    table = malloc(ri.action_unit_count * sizeof *table);
    scratch = malloc((size_t)n * 12);
    if (!rest || !target || !table || !scratch)
        goto oom;
    fm_face_evaluate(face, rest, 12);
    for (int c = 0; c < CONFIGS; c++) {
        int32_t space = c < 2 ? FM_SOLVE_ARKIT : FM_SOLVE_ACTION_UNITS;
        float factor = c % 2 ? 0.0f : -1.0f; /* -1: keep the defaults */
        if (make_solver(rig, space, 0, 0, NULL, factor, &solvers[c], &err) != FM_OK) {
            fail(CONFIG_NAMES[c], &err);
            goto cleanup;
        }
        values[c] = malloc(unknowns(solvers[c]) * sizeof(float));
        if (!values[c])
            goto oom;
    }
    uint32_t au_count = unknowns(solvers[2]);
    /* Each shape's motion energy at rest, sum_i |dp_i/dw|^2 (a difference quotient at weight
     * 0.01), and S, their mean over the shapes that move: with them, the weight a default solve
     * gives a shape that no other shape can help fit follows from E(w) = a (w - 1)^2 + S (r w^2
     * + 2 s w): w = (a - s S) / (a + r S), the `alone` column. */
    double energy[ARKIT_COUNT], mean_energy = 0.0;
    uint32_t energetic = 0;
    fm_solver_desc defaults;
    fm_solver_desc_default(&defaults);
    for (uint32_t s = 0; s < ARKIT_COUNT; s++) {
        const float h = 0.01f;
        float weights[ARKIT_COUNT] = {0};
        weights[s] = h;
        if (fm_face_set_arkit(face, weights, ARKIT_COUNT, &err) != FM_OK) {
            fail("fm_face_set_arkit", &err);
            goto cleanup;
        }
        fm_face_evaluate(face, target, 12);
        energy[s] = 0.0;
        for (uint32_t i = 0; i < 3 * n; i++) {
            double d = (target[i] - rest[i]) / h;
            energy[s] += d * d;
        }
        if (energy[s] > 0.0) {
            mean_energy += energy[s];
            energetic++;
        }
    }
    mean_energy /= energetic ? energetic : 1;
    printf("%u vertices, %u action units, eye distance %.4g; errors and motion over it; weight:\n"
           "the shape's own solved weight; alone: the weight the default factors give a shape\n"
           "alone (from its motion energy); AU err: the largest difference from the table's\n"
           "unit values; units: those solved above 0.01\n",
           (unsigned)n, (unsigned)au_count, scale);
    printf("%-2s %-19s %7s |", "", "", "");
    for (int c = 0; c < CONFIGS; c++)
        printf(" %-*s|", c == 0 ? 32 : 25, CONFIG_NAMES[c]);
    printf("\n%-2s %-19s %7s |", "#", "shape", "motion");
    for (int c = 0; c < CONFIGS; c++) {
        printf(" %8s %8s %6s", "rms", "max", c < 2 ? "weight" : "AU err");
        printf(c == 0 ? " %6s |" : " |", "alone");
    }
    printf(" units (default factors | factors 0)\n");

    for (uint32_t s = 0; s < ARKIT_COUNT; s++) {
        fm_arkit_shape shape = {.struct_size = sizeof shape};
        fm_result r = fm_arkit_get_shape(s, &shape);
        if (r != FM_OK) {
            fail_code("fm_arkit_get_shape", r);
            goto cleanup;
        }
        float weights[ARKIT_COUNT] = {0};
        weights[s] = 1.0f;
        if (fm_face_set_arkit(face, weights, ARKIT_COUNT, &err) != FM_OK) {
            fail("fm_face_set_arkit", &err);
            goto cleanup;
        }
        fm_face_evaluate(face, target, 12);
        double motion = max_distance(target, rest, n) / scale;
        int moves = motion > STILL;
        table_units(rig, &shape, table, au_count);
        printf("%2u %-19s %7.4f |", (unsigned)s, shape.name, motion);
        for (int c = 0; c < CONFIGS; c++) {
            fm_solve_report rep = {.struct_size = sizeof rep};
            uint32_t count = unknowns(solvers[c]);
            r = fm_solver_solve(solvers[c], target, 12, NULL, values[c], count, &rep);
            if (r != FM_OK) {
                fprintf(stderr, "bench_solve: %s, %s: ", shape.name, CONFIG_NAMES[c]);
                fail_code("fm_solver_solve", r);
                goto cleanup;
            }
            double rms = rep.rms_error / scale, max = rep.max_error / scale;
            double figure; /* the shape's weight (ARKit), the units' worst difference (AU) */
            if (c < 2) {
                figure = values[c][s];
                if (moves && fabs(figure - 1.0) <= 0.01)
                    weight_ok[c]++;
            } else {
                figure = 0.0;
                for (uint32_t k = 0; k < count; k++)
                    figure = fmax(figure, fabs(values[c][k] - table[k]));
                if (moves && figure <= 0.01)
                    units_ok[c]++;
            }
            if (moves) {
                rel_max[c][moving] = max / motion;
                rel_rms[c][moving] = rms / motion;
            } else {
                double largest = 0.0;
                for (uint32_t k = 0; k < count; k++)
                    largest = fmax(largest, fabs(values[c][k]));
                still_zero[c] += largest <= 0.01;
            }
            printf(" %8.2e %8.2e %6.3f", rms, max, figure);
            if (c == 0) {
                double a = energy[s], S = mean_energy;
                double alone = a > 0.0 ? (a - defaults.sparsity * S) /
                                             (a + defaults.regularization * S)
                                       : 0.0;
                alone = alone < 0.0 ? 0.0 : alone;
                printf(" %6.3f", alone);
                /* The solver must do at least as well as that one-shape answer. */
                float one[ARKIT_COUNT] = {0};
                one[s] = (float)alone;
                double e_one = arkit_objective(face, one, target, scratch, n, S,
                                               defaults.regularization, defaults.sparsity);
                double e_solved = arkit_objective(face, values[0], target, scratch, n, S,
                                                  defaults.regularization, defaults.sparsity);
                if (moves && e_solved > e_one * (1.0 + 1e-3)) {
                    worse++;
                    worst_ratio = fmax(worst_ratio, e_solved / e_one);
                }
            }
            printf(" |");
        }
        if (moves) {
            print_units_found(rig, values[2], au_count);
            printf(" |");
            print_units_found(rig, values[3], au_count);
            printf("\n");
            moving++;
        } else {
            printf(" moves nothing on this rig\n");
            still++;
        }
    }

    printf("summary over the %u shapes that move (the fit error over the shape's own largest\n"
           "motion), and the %u that move nothing:\n",
           (unsigned)moving, (unsigned)still);
    for (int c = 0; c < CONFIGS; c++) {
        double worst_max = quantile(rel_max[c], moving, 1.0);
        double median_max = quantile(rel_max[c], moving, 0.5);
        double worst_rms = quantile(rel_rms[c], moving, 1.0);
        double median_rms = quantile(rel_rms[c], moving, 0.5);
        printf("  %-22s max error: worst %8.2e median %8.2e; rms: worst %8.2e median %8.2e\n"
               "  %-22s ",
               CONFIG_NAMES[c], worst_max, median_max, worst_rms, median_rms, "");
        if (c < 2)
            printf("weight within 0.01 of 1: %u of %u", (unsigned)weight_ok[c], (unsigned)moving);
        else
            printf("units within 0.01 of the table's: %u of %u", (unsigned)units_ok[c],
                   (unsigned)moving);
        printf("; still shapes solved to all 0: %u of %u\n", (unsigned)still_zero[c],
               (unsigned)still);
    }
    printf("  default ARKit solves whose objective E (computed here, through the face) is above\n"
           "  that of the one-shape answer (its weight at `alone`, the others 0): %u",
           (unsigned)worse);
    if (worse)
        printf(", worst E ratio %.4f", worst_ratio);
    printf("\n");
    printf("  (shapes with the same motion, or a sum of others, such as mouthPressLeft/Right,\n"
           "  each half of mouthClose's AU24, cannot come back at weight 1 in ARKit space: their\n"
           "  fit error is the figure to read)\n\n");
    status = 0;
    goto cleanup;
oom:
    fprintf(stderr, "bench_solve: out of memory\n");
cleanup:
    for (int c = 0; c < CONFIGS; c++) {
        fm_solver_destroy(solvers[c]);
        free(values[c]);
    }
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    free(rest);
    free(target);
    free(table);
    free(scratch);
    return status;
}

/* ---- 2. MediaPipe landmark tracks into action units --------------------------------------- */

#define MEDIAPIPE_LANDMARKS 468u
#define KEY_FRAMES 25u /* frames between the capture's keys */

static const char *const CAPTURE_UNITS[] = {"AU1",  "AU2",  "AU4",  "AU6",   "AU12L",
                                            "AU12R", "AU15", "AU20", "AU25",  "AU26",
                                            "AU27", "AU45L", "AU45R"};
#define CAPTURE_UNIT_COUNT (sizeof CAPTURE_UNITS / sizeof CAPTURE_UNITS[0])
static const double NOISE_LEVELS[] = {0.0, 0.002, 0.01}; /* of the eye distance, per axis */
#define NOISE_LEVEL_COUNT (sizeof NOISE_LEVELS / sizeof NOISE_LEVELS[0])

/* The MediaPipe canonical face rigged as the tool rigs it: mouth and eyes opened
 * (fm_mesh_prepare), then fm_rig_create_from_landmarks on the known landmark table. The
 * rig's mesh keeps the 468 landmark ids as its first vertices. */
static int mediapipe_rig(const char *path, fm_rig **out)
{
    fm_error err;
    fm_mesh *raw = NULL, *mesh = NULL;
    *out = NULL;
    if (fm_obj_load(path, NULL, &raw, &err) != FM_OK)
        return fail("fm_obj_load", &err);
    fm_mesh_info mi = {.struct_size = sizeof mi};
    fm_mesh_get_info(raw, &mi);
    fm_mesh_prepare_desc pd;
    fm_mesh_prepare_desc_default(&pd);
    fm_result r = fm_known_landmarks("mediapipe", mi.vertex_count, &pd.landmarks,
                                     &pd.landmark_count);
    if (r != FM_OK) {
        fm_mesh_destroy(raw);
        return fail_code("fm_known_landmarks", r);
    }
    r = fm_mesh_prepare(raw, &pd, &mesh, NULL, &err);
    fm_mesh_destroy(raw);
    if (r != FM_OK)
        return fail("fm_mesh_prepare", &err);
    r = fm_rig_create_from_landmarks(mesh, NULL, out, &err);
    fm_mesh_destroy(mesh);
    return r != FM_OK ? fail("fm_rig_create_from_landmarks", &err) : 0;
}

/* The capture's truth: per frame the rig's action unit values (the capture units a smooth,
 * random mix in [0, 1], the others 0) and a random similarity. */
typedef struct capture {
    uint32_t frames, units;
    uint32_t unit_index[CAPTURE_UNIT_COUNT];
    float *values;    /* frames x units */
    double *pose;     /* frames x 13: scale, rotation (9, row-major), translation (3) */
    float *positions; /* frames x 468 x 3: the posed landmarks before noise */
} capture;

static float smoothstep(float a, float b, float t)
{
    t = t * t * (3.0f - 2.0f * t);
    return a + (b - a) * t;
}

/* Fills the truth. Keys every KEY_FRAMES frames hold each capture unit at 0 (half the time) or
 * at a uniform value, eased from key to key, so units come and go as in a performance. */
static int capture_make(capture *cap, const fm_rig *rig, fm_face *face, uint32_t frames,
                        double eye)
{
    fm_error err;
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_get_info(rig, &ri);
    uint32_t keys = frames / KEY_FRAMES + 2;
    float *key = malloc((size_t)keys * CAPTURE_UNIT_COUNT * sizeof *key);
    float *all = malloc((size_t)ri.vertex_count * 12);
    cap->frames = frames;
    cap->units = ri.action_unit_count;
    cap->values = calloc((size_t)frames * cap->units, sizeof *cap->values);
    cap->pose = malloc((size_t)frames * 13 * sizeof *cap->pose);
    cap->positions = malloc((size_t)frames * MEDIAPIPE_LANDMARKS * 12);
    int status = 1;
    if (!key || !all || !cap->values || !cap->pose || !cap->positions) {
        fprintf(stderr, "bench_solve: out of memory\n");
        goto cleanup;
    }
    for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++) {
        if (fm_rig_find_action_unit(rig, CAPTURE_UNITS[u], &cap->unit_index[u]) != FM_OK) {
            fprintf(stderr, "bench_solve: the MediaPipe rig has no %s\n", CAPTURE_UNITS[u]);
            goto cleanup;
        }
    }
    rng r = {0x5eed5eed12345678ull};
    for (uint32_t k = 0; k < keys * CAPTURE_UNIT_COUNT; k++)
        key[k] = uniform(&r) < 0.5 ? 0.0f : (float)uniform(&r);
    for (uint32_t f = 0; f < frames; f++) {
        uint32_t k = f / KEY_FRAMES;
        float t = (float)(f % KEY_FRAMES) / KEY_FRAMES;
        float *v = cap->values + (size_t)f * cap->units;
        for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++)
            v[cap->unit_index[u]] = smoothstep(key[k * CAPTURE_UNIT_COUNT + u],
                                               key[(k + 1) * CAPTURE_UNIT_COUNT + u], t);
        if (fm_face_set_action_units(face, v, cap->units, &err) != FM_OK) {
            fail("fm_face_set_action_units", &err);
            goto cleanup;
        }
        fm_face_evaluate(face, all, 12);
        /* The pose: up to 30 degrees about any axis, scale log-uniform in [0.5, 2], a shift of
         * up to 5 eye distances (in the rig's units, scaled) along each axis. */
        double *pose = cap->pose + (size_t)f * 13, R[9];
        double s = exp(log(0.5) + uniform(&r) * log(4.0));
        random_rotation(&r, uniform(&r) * 30.0 * PI / 180.0, R);
        pose[0] = s;
        memcpy(pose + 1, R, sizeof R);
        for (int a = 0; a < 3; a++)
            pose[10 + a] = (uniform(&r) * 10.0 - 5.0) * eye * s;
        float *out = cap->positions + (size_t)f * MEDIAPIPE_LANDMARKS * 3;
        for (uint32_t i = 0; i < MEDIAPIPE_LANDMARKS; i++) {
            const float *p = all + 3 * i;
            for (int a = 0; a < 3; a++)
                out[3 * i + a] = (float)(s * (R[3 * a] * p[0] + R[3 * a + 1] * p[1] +
                                              R[3 * a + 2] * p[2]) +
                                         pose[10 + a]);
        }
    }
    status = 0;
cleanup:
    free(key);
    free(all);
    return status;
}

static void capture_free(capture *cap)
{
    free(cap->values);
    free(cap->pose);
    free(cap->positions);
}

static int section_mediapipe(const options *opt)
{
    int status = 1;
    char path[PATH_SIZE];
    fm_error err;
    fm_rig *rig = NULL;
    fm_face *face = NULL;
    fm_solver *solver = NULL;
    capture cap = {0};
    float *noisy = NULL, *solved = NULL, *cold = NULL;
    double *e_truth = NULL, *e_all = NULL, *fit = NULL, *rot = NULL, *scl = NULL;
    double *e_muscle = NULL;
    float *act_truth = NULL, *act_solved = NULL;
    double unit_mean[NOISE_LEVEL_COUNT][CAPTURE_UNIT_COUNT];
    uint32_t ids[MEDIAPIPE_LANDMARKS];

    printf("== 2. MediaPipe landmark tracks into action units ==\n");
    snprintf(path, sizeof path, "%s/mediapipe/canonical_face_model.obj",
             opt->facedata ? opt->facedata : ".");
    FILE *probe = opt->facedata ? fopen(path, "rb") : NULL;
    if (!probe) {
        printf("skipped: no %s (give --facedata DIR)\n\n", path);
        return 0;
    }
    fclose(probe);
    if (mediapipe_rig(path, &rig) != 0)
        goto cleanup;
    double eye = rig_scale(rig);
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = rig;
    if (fm_face_create(&fd, &face, &err) != FM_OK) {
        fail("fm_face_create", &err);
        goto cleanup;
    }
    for (uint32_t i = 0; i < MEDIAPIPE_LANDMARKS; i++)
        ids[i] = i;
    if (make_solver(rig, FM_SOLVE_ACTION_UNITS, FM_SOLVE_ALIGN, MEDIAPIPE_LANDMARKS, ids, -1.0f,
                    &solver, &err) != FM_OK) {
        fail("fm_solver_create (MediaPipe, ALIGN)", &err);
        goto cleanup;
    }
    if (capture_make(&cap, rig, face, opt->frames, eye) != 0)
        goto cleanup;
    uint32_t units = cap.units, frames = cap.frames;
    if (unknowns(solver) != units) {
        fprintf(stderr, "bench_solve: the solver has %u unknowns, the rig %u action units\n",
                (unsigned)unknowns(solver), (unsigned)units);
        goto cleanup;
    }
    noisy = malloc((size_t)MEDIAPIPE_LANDMARKS * 12);
    solved = malloc(units * sizeof *solved);
    cold = malloc(units * sizeof *cold);
    e_truth = malloc((size_t)frames * CAPTURE_UNIT_COUNT * sizeof *e_truth);
    e_all = malloc((size_t)frames * units * sizeof *e_all);
    fit = malloc(frames * sizeof *fit);
    rot = malloc(frames * sizeof *rot);
    scl = malloc(frames * sizeof *scl);
    e_muscle = malloc(frames * sizeof *e_muscle);
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_get_info(rig, &ri);
    act_truth = malloc(ri.muscle_count * sizeof *act_truth);
    act_solved = malloc(ri.muscle_count * sizeof *act_solved);
    if (!noisy || !solved || !cold || !e_truth || !e_all || !fit || !rot || !scl || !e_muscle ||
        !act_truth || !act_solved) {
        fprintf(stderr, "bench_solve: out of memory\n");
        goto cleanup;
    }
    /* What a solver that answers 0 would score: the mean truth value. */
    double zero_truth = 0.0, zero_all = 0.0;
    for (uint32_t f = 0; f < frames; f++)
        for (uint32_t u = 0; u < units; u++) {
            double v = cap.values[(size_t)f * units + u];
            zero_all += v;
        }
    zero_truth = zero_all / ((double)frames * CAPTURE_UNIT_COUNT);
    zero_all /= (double)frames * units;
    printf("%u frames of %u of the rig's %u units (", (unsigned)frames,
           (unsigned)CAPTURE_UNIT_COUNT, (unsigned)units);
    for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++)
        printf("%s%s", u ? " " : "", CAPTURE_UNITS[u]);
    printf("),\neased between random keys every %u frames; each frame's %u landmarks moved by a\n"
           "random similarity (up to 30 degrees, scale 0.5-2, shift up to 5 eye distances) and\n"
           "Gaussian noise per axis; FM_SOLVE_ALIGN, action units, default factors, warm start\n"
           "from the previous frame. Mean |truth| (the error of answering 0): %.4f over the\n"
           "capture's units, %.4f over all. Fit rms over the eye distance (noise adds about\n"
           "sigma * sqrt(3)); scale error = |found / true - 1|; muscle err: per frame the\n"
           "largest difference of a muscle's activation from the truth's (units of the same\n"
           "motion, such as AU43/45/46 or AU26/27, differ in name only there).\n",
           (unsigned)KEY_FRAMES, (unsigned)MEDIAPIPE_LANDMARKS, zero_truth, zero_all);
    printf("%-6s | %-17s | %-17s | %-17s | %-17s | %-26s | %-17s | %s\n", "noise",
           "AU err (capture)", "AU err (all)", "muscle err", "rotation err deg",
           "fit rms / eye", "scale err", "iterations");
    printf("%-6s | %8s %8s | %8s %8s | %8s %8s | %8s %8s | %8s %8s %8s | %8s %8s | %s\n", "",
           "mean", "p90", "mean", "p90", "mean", "p90", "mean", "p90", "mean", "p90", "max",
           "mean", "p90", "mean");

    for (uint32_t level = 0; level < NOISE_LEVEL_COUNT; level++) {
        rng r = {0x0123456789abcdefull + level};
        double iterations = 0.0;
        uint32_t stuck = 0, stuck_frame = 0; /* warm fits worse than a cold solve's */
        double stuck_warm = 0.0, stuck_cold = 0.0;
        for (uint32_t f = 0; f < frames; f++) {
            const double *pose = cap.pose + (size_t)f * 13;
            const float *clean = cap.positions + (size_t)f * MEDIAPIPE_LANDMARKS * 3;
            double sigma = NOISE_LEVELS[level] * eye * pose[0];
            for (uint32_t i = 0; i < 3 * MEDIAPIPE_LANDMARKS; i++)
                noisy[i] = (float)(clean[i] + sigma * gaussian(&r));
            fm_solve_report rep = {.struct_size = sizeof rep};
            fm_result res = fm_solver_solve(solver, noisy, 12, f ? solved : NULL, solved, units,
                                            &rep);
            if (res != FM_OK) {
                fprintf(stderr, "bench_solve: frame %u: ", (unsigned)f);
                fail_code("fm_solver_solve", res);
                goto cleanup;
            }
            /* The same frame from 0: a warm start should never fit clearly worse. */
            fm_solve_report rep_cold = {.struct_size = sizeof rep_cold};
            res = fm_solver_solve(solver, noisy, 12, NULL, cold, units, &rep_cold);
            if (res != FM_OK) {
                fprintf(stderr, "bench_solve: frame %u, from 0: ", (unsigned)f);
                fail_code("fm_solver_solve", res);
                goto cleanup;
            }
            if (rep.rms_error > 1.5f * rep_cold.rms_error + 1e-6f * (float)eye) {
                if (rep.rms_error - rep_cold.rms_error > stuck_warm - stuck_cold) {
                    stuck_frame = f;
                    stuck_warm = rep.rms_error;
                    stuck_cold = rep_cold.rms_error;
                }
                stuck++;
            }
            const float *truth = cap.values + (size_t)f * units;
            for (uint32_t u = 0; u < units; u++)
                e_all[(size_t)f * units + u] = fabs(solved[u] - truth[u]);
            for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++) {
                uint32_t k = cap.unit_index[u];
                e_truth[(size_t)f * CAPTURE_UNIT_COUNT + u] = fabs(solved[k] - truth[k]);
            }
            /* The activations both sets of values resolve to, through the face. */
            if (fm_face_set_action_units(face, truth, units, &err) != FM_OK ||
                fm_face_get_activations(face, act_truth, ri.muscle_count) != FM_OK ||
                fm_face_set_action_units(face, solved, units, &err) != FM_OK ||
                fm_face_get_activations(face, act_solved, ri.muscle_count) != FM_OK) {
                fail("the activations of a frame", &err);
                goto cleanup;
            }
            e_muscle[f] = 0.0;
            for (uint32_t m = 0; m < ri.muscle_count; m++)
                e_muscle[f] = fmax(e_muscle[f], fabs(act_solved[m] - act_truth[m]));
            fit[f] = rep.rms_error / eye;
            rot[f] = rotation_angle_deg(rep.rotation, pose + 1);
            scl[f] = fabs(rep.scale / pose[0] - 1.0);
            iterations += rep.iterations;
        }
        uint32_t nt = frames * (uint32_t)CAPTURE_UNIT_COUNT, na = frames * units;
        for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++) {
            double sum = 0.0;
            for (uint32_t f = 0; f < frames; f++)
                sum += e_truth[(size_t)f * CAPTURE_UNIT_COUNT + u];
            unit_mean[level][u] = sum / frames;
        }
        /* worst frame first: quantile sorts */
        uint32_t worst = 0;
        for (uint32_t f = 1; f < frames; f++)
            worst = fit[f] > fit[worst] ? f : worst;
        double fit_max = fit[worst];
        printf("%5.1f%% | %8.4f %8.4f | %8.4f %8.4f | %8.4f %8.4f | %8.2e %8.2e | %8.2e %8.2e "
               "%8.2e | %8.2e %8.2e | %.1f (worst fit: frame %u)\n",
               NOISE_LEVELS[level] * 100.0, mean_of(e_truth, nt), quantile(e_truth, nt, 0.9),
               mean_of(e_all, na), quantile(e_all, na, 0.9), mean_of(e_muscle, frames),
               quantile(e_muscle, frames, 0.9), mean_of(rot, frames), quantile(rot, frames, 0.9),
               mean_of(fit, frames), quantile(fit, frames, 0.9), fit_max, mean_of(scl, frames),
               quantile(scl, frames, 0.9), iterations / frames, (unsigned)worst);
        if (stuck)
            printf("       warm start fits worse than from 0 (rms above 1.5x) in %u frames;"
                   " worst:\n"
                   "       frame %u, rms %.2e warm against %.2e from 0 (over the eye distance)\n",
                   (unsigned)stuck, (unsigned)stuck_frame, stuck_warm / eye, stuck_cold / eye);
    }
    printf("mean AU error per capture unit:\n%-6s |", "noise");
    for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++)
        printf(" %6s", CAPTURE_UNITS[u]);
    printf("\n");
    for (uint32_t level = 0; level < NOISE_LEVEL_COUNT; level++) {
        printf("%5.1f%% |", NOISE_LEVELS[level] * 100.0);
        for (uint32_t u = 0; u < CAPTURE_UNIT_COUNT; u++)
            printf(" %6.3f", unit_mean[level][u]);
        printf("\n");
    }
    printf("\n");
    status = 0;
cleanup:
    capture_free(&cap);
    free(e_muscle);
    free(act_truth);
    free(act_solved);
    fm_solver_destroy(solver);
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    free(noisy);
    free(solved);
    free(cold);
    free(e_truth);
    free(e_all);
    free(fit);
    free(rot);
    free(scl);
    return status;
}

/* ---- 3. speed ----------------------------------------------------------------------------- */

/* Median time in microseconds of `runs` solves of one target, each from `initial`. */
static int time_solve(fm_solver *solver, const float *target, const float *initial, float *out,
                      uint32_t count, uint32_t runs, double *us, uint32_t *iterations)
{
    double *t = malloc(runs * sizeof *t);
    if (!t)
        return fail_code("time_solve", FM_ERR_OUT_OF_MEMORY);
    fm_solve_report rep = {.struct_size = sizeof rep};
    for (uint32_t k = 0; k < runs + 3; k++) { /* the first 3 warm the caches */
        uint64_t t0 = now_ns();
        fm_result r = fm_solver_solve(solver, target, 12, initial, out, count, &rep);
        uint64_t t1 = now_ns();
        if (r != FM_OK) {
            free(t);
            return fail_code("fm_solver_solve", r);
        }
        if (k >= 3)
            t[k - 3] = (double)(t1 - t0) * 1e-3;
        sink += out[0];
    }
    *us = median(t, runs);
    *iterations = rep.iterations;
    free(t);
    return 0;
}

/* Median time in microseconds of fm_face_evaluate of the face's whole mesh. */
static double time_evaluate(const fm_face *face, float *out, uint32_t runs)
{
    double *t = malloc(runs * sizeof *t);
    if (!t)
        return NAN;
    for (uint32_t k = 0; k < runs + 3; k++) {
        uint64_t t0 = now_ns();
        fm_face_evaluate(face, out, 12);
        uint64_t t1 = now_ns();
        if (k >= 3)
            t[k - 3] = (double)(t1 - t0) * 1e-3;
        sink += out[0];
    }
    double m = median(t, runs);
    free(t);
    return m;
}

/* Median time in microseconds of fm_solver_create (and destroy, outside the clock). */
static int time_create(const fm_rig *rig, uint32_t flags, uint32_t count, const uint32_t *ids,
                       uint32_t runs, double *us)
{
    fm_error err;
    double *t = malloc(runs * sizeof *t);
    if (!t)
        return fail_code("time_create", FM_ERR_OUT_OF_MEMORY);
    for (uint32_t k = 0; k < runs; k++) {
        fm_solver *s;
        uint64_t t0 = now_ns();
        fm_result r = make_solver(rig, FM_SOLVE_ACTION_UNITS, flags, count, ids, -1.0f, &s, &err);
        uint64_t t1 = now_ns();
        if (r != FM_OK) {
            free(t);
            return fail("fm_solver_create", &err);
        }
        fm_solver_destroy(s);
        t[k] = (double)(t1 - t0) * 1e-3;
    }
    *us = median(t, runs);
    free(t);
    return 0;
}

/* Whether action unit `unit` drives a rotation muscle (which makes a solve iterate). */
static int unit_rotates(const fm_rig *rig, uint32_t unit)
{
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_get_info(rig, &ri);
    fm_action_unit_desc d;
    fm_action_unit_desc_default(&d);
    if (fm_rig_get_action_unit(rig, unit, &d) != FM_OK)
        return 0;
    for (uint32_t c = 0; c < d.channel_count; c++) {
        uint32_t m;
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
        if (fm_muscles_find(ri.muscles, d.muscles[c], &m) == FM_OK &&
            fm_muscles_get_muscle(ri.muscles, m, &md, NULL) == FM_OK &&
            md.kind == FM_MUSCLE_ROTATION)
            return 1;
    }
    return 0;
}

/* Poses the face at the named units (others 0) and evaluates it into out. */
static int pose_face(fm_face *face, const char *const *names, const float *values, int count,
                     float *out)
{
    fm_error err;
    fm_face_reset(face);
    for (int k = 0; k < count; k++)
        if (fm_face_set_action_unit(face, names[k], values[k], &err) != FM_OK)
            return fail(names[k], &err);
    fm_face_evaluate(face, out, 12);
    return 0;
}

static void print_speed(const char *what, double us, uint32_t iterations, double baseline)
{
    printf("  %-50s %9.1f us  %5.1f x evaluate  (%u iterations)\n", what, us, us / baseline,
           (unsigned)iterations);
}

static int section_speed(const options *opt)
{
    int status = 1;
    char path[PATH_SIZE];
    fm_error err;
    fm_rig *rig = NULL, *mp_rig = NULL;
    fm_face *face = NULL, *mp_face = NULL;
    fm_solver *solver = NULL, *mp_solver = NULL;
    float *target = NULL, *out = NULL, *mp_out = NULL, *values = NULL;
    uint32_t ids[MEDIAPIPE_LANDMARKS], runs = opt->runs, create_runs = runs / 10 + 1;
    capture cap = {0};

    printf("== 3. Speed: median of %u solves (%u for fm_solver_create), from 0 (cold) and from\n"
           "the answer (warm), against one fm_face_evaluate of the same rig ==\n",
           (unsigned)runs, (unsigned)create_runs);
    if (fm_rig_create_default(NULL, &rig, &err) != FM_OK) {
        fail("fm_rig_create_default", &err);
        goto cleanup;
    }
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_get_info(rig, &ri);
    fm_face_desc fd;
    fm_face_desc_default(&fd);
    fd.rig = rig;
    if (fm_face_create(&fd, &face, &err) != FM_OK ||
        make_solver(rig, FM_SOLVE_ACTION_UNITS, 0, 0, NULL, -1.0f, &solver, &err) != FM_OK) {
        fail("the default rig's face and solver", &err);
        goto cleanup;
    }
    uint32_t count = unknowns(solver);
    target = malloc((size_t)ri.vertex_count * 12);
    out = malloc((size_t)ri.vertex_count * 12);
    values = malloc(MAX_UNITS * sizeof *values);
    if (!target || !out || !values || count > MAX_UNITS) {
        fprintf(stderr, "bench_solve: out of memory\n");
        goto cleanup;
    }
    /* (a) displacement muscles only; (b) the same with the jaw and lids, which rotate. The
     * baseline is an evaluate at (b): at rest a face only copies its rest positions out. */
    static const char *const pose_units[] = {"AU1", "AU4", "AU6", "AU12", "AU15", "AU20",
                                             "AU27", "AU45"};
    static const float pose_values[] = {0.4f, 0.3f, 0.5f, 0.7f, 0.2f, 0.3f, 0.5f, 0.6f};
    if (pose_face(face, pose_units, pose_values, 8, target) != 0)
        goto cleanup;
    double evaluate_us = time_evaluate(face, out, runs);
    double create_us;
    if (time_create(rig, 0, 0, NULL, create_runs, &create_us) != 0)
        goto cleanup;
    printf("default rig, %u vertices, %u action units: fm_face_evaluate (at (b)) %.1f us,\n"
           "fm_solver_create %.1f us\n",
           (unsigned)ri.vertex_count, (unsigned)count, evaluate_us, create_us);
    for (int with_rotations = 0; with_rotations < 2; with_rotations++) {
        int n_units = with_rotations ? 8 : 6;
        if (pose_face(face, pose_units, pose_values, n_units, target) != 0)
            goto cleanup;
        int rotates = 0;
        for (int k = 0; k < n_units; k++) {
            uint32_t index;
            if (fm_rig_find_action_unit(rig, pose_units[k], &index) == FM_OK)
                rotates |= unit_rotates(rig, index);
        }
        char what[160];
        int len = snprintf(what, sizeof what, "%s", with_rotations ? "(b)" : "(a)");
        for (int k = 0; k < n_units; k++)
            len += snprintf(what + len, sizeof what - (size_t)len, " %s", pose_units[k]);
        if (rotates != with_rotations)
            printf("  note: this pose %s a rotation muscle\n", rotates ? "drives" : "has no");
        double us;
        uint32_t iterations;
        if (time_solve(solver, target, NULL, values, count, runs, &us, &iterations) != 0)
            goto cleanup;
        print_speed(what, us, iterations, evaluate_us);
        strcat(what, ", warm");
        if (time_solve(solver, target, values, values, count, runs, &us, &iterations) != 0)
            goto cleanup;
        print_speed(what, us, iterations, evaluate_us);
    }

    /* (c) the MediaPipe rig's 468 landmarks, posed and 0.2% noisy, with the pose found too. */
    snprintf(path, sizeof path, "%s/mediapipe/canonical_face_model.obj",
             opt->facedata ? opt->facedata : ".");
    FILE *probe = opt->facedata ? fopen(path, "rb") : NULL;
    if (!probe) {
        printf("MediaPipe rig: skipped (no %s)\n", path);
        status = 0;
        goto cleanup;
    }
    fclose(probe);
    if (mediapipe_rig(path, &mp_rig) != 0)
        goto cleanup;
    fm_rig_info mi = {.struct_size = sizeof mi};
    fm_rig_get_info(mp_rig, &mi);
    fd.rig = mp_rig;
    if (fm_face_create(&fd, &mp_face, &err) != FM_OK) {
        fail("fm_face_create (MediaPipe)", &err);
        goto cleanup;
    }
    for (uint32_t i = 0; i < MEDIAPIPE_LANDMARKS; i++)
        ids[i] = i;
    if (make_solver(mp_rig, FM_SOLVE_ACTION_UNITS, FM_SOLVE_ALIGN, MEDIAPIPE_LANDMARKS, ids, -1.0f,
                    &mp_solver, &err) != FM_OK) {
        fail("fm_solver_create (MediaPipe, ALIGN)", &err);
        goto cleanup;
    }
    mp_out = malloc((size_t)mi.vertex_count * 12);
    if (!mp_out || unknowns(mp_solver) > MAX_UNITS) {
        fprintf(stderr, "bench_solve: out of memory\n");
        goto cleanup;
    }
    double eye = rig_scale(mp_rig);
    if (capture_make(&cap, mp_rig, mp_face, KEY_FRAMES + 1, eye) != 0)
        goto cleanup;
    /* The capture's frame 10, between two keys, with noise of 0.2% of the eye distance. */
    float *landmarks = cap.positions + 10 * MEDIAPIPE_LANDMARKS * 3;
    rng r = {42};
    for (uint32_t i = 0; i < 3 * MEDIAPIPE_LANDMARKS; i++)
        landmarks[i] += (float)(0.002 * eye * cap.pose[10 * 13] * gaussian(&r));
    const float *frame_values = cap.values + 10 * cap.units;
    if (fm_face_set_action_units(mp_face, frame_values, cap.units, &err) != FM_OK) {
        fail("fm_face_set_action_units", &err);
        goto cleanup;
    }
    double mp_evaluate_us = time_evaluate(mp_face, mp_out, runs);
    if (time_create(mp_rig, FM_SOLVE_ALIGN, MEDIAPIPE_LANDMARKS, ids, create_runs, &create_us) !=
        0)
        goto cleanup;
    printf("MediaPipe rig, %u vertices (%u landmarks solved), %u action units: fm_face_evaluate\n"
           "(at frame 10) %.1f us, fm_solver_create (ALIGN) %.1f us\n",
           (unsigned)mi.vertex_count, (unsigned)MEDIAPIPE_LANDMARKS,
           (unsigned)unknowns(mp_solver), mp_evaluate_us, create_us);
    double us;
    uint32_t iterations, mp_count = unknowns(mp_solver);
    if (time_solve(mp_solver, landmarks, NULL, values, mp_count, runs, &us, &iterations) != 0)
        goto cleanup;
    print_speed("(c) capture frame 10, ALIGN, 0.2% noise", us, iterations, mp_evaluate_us);
    if (time_solve(mp_solver, landmarks, values, values, mp_count, runs, &us, &iterations) != 0)
        goto cleanup;
    print_speed("(c) capture frame 10, ALIGN, 0.2% noise, warm", us, iterations, mp_evaluate_us);
    status = 0;
cleanup:
    capture_free(&cap);
    fm_solver_destroy(solver);
    fm_solver_destroy(mp_solver);
    fm_face_destroy(face);
    fm_face_destroy(mp_face);
    fm_rig_destroy(rig);
    fm_rig_destroy(mp_rig);
    free(target);
    free(out);
    free(mp_out);
    free(values);
    return status;
}

/* ---- command line ------------------------------------------------------------------------- */

static void usage(FILE *f)
{
    fprintf(f,
            "usage: bench_solve [--runs N] [--frames N] [--facedata DIR] [--help]\n"
            "Prints the solver's figures: the ARKit table solved back on the default rig, a\n"
            "synthetic MediaPipe capture solved into action units, and the time of a solve.\n"
            "  --runs N       timed solves per speed figure (default %u)\n"
            "  --frames N     frames of the synthetic capture (default %u)\n"
            "  --facedata DIR the reference data folder, for mediapipe/ (default: %s)\n",
            (unsigned)DEFAULT_RUNS, (unsigned)DEFAULT_FRAMES,
#ifdef FM_FACEDATA_DIR
            FM_FACEDATA_DIR
#else
            "none"
#endif
    );
}

static int parse_count(const char *flag, const char *text, uint32_t *out)
{
    char *end;
    errno = 0;
    unsigned long v = text ? strtoul(text, &end, 10) : 0;
    if (!text || errno || end == text || *end || text[0] == '-' || v < 1 || v > 100000ul) {
        fprintf(stderr, "bench_solve: %s expects a whole number from 1 to 100000, got '%s'\n",
                flag, text ? text : "");
        return 0;
    }
    *out = (uint32_t)v;
    return 1;
}

int main(int argc, char **argv)
{
    options opt = {DEFAULT_RUNS, DEFAULT_FRAMES, NULL};
#ifdef FM_FACEDATA_DIR
    opt.facedata = FM_FACEDATA_DIR;
#endif
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(a, "--runs") == 0 || strcmp(a, "--frames") == 0) {
            if (!parse_count(a, value, a[2] == 'r' ? &opt.runs : &opt.frames))
                return 2;
            i++;
        } else if (strcmp(a, "--facedata") == 0 && value) {
            opt.facedata = value;
            i++;
        } else {
            usage(stderr);
            return 2;
        }
    }
    printf("libfacemuscle %s: bench_solve\n\n", fm_version_string());
    if (section_arkit() != 0 || section_mediapipe(&opt) != 0 || section_speed(&opt) != 0)
        return 1;
    printf("control sum: %.6g\n", sink);
    return 0;
}
