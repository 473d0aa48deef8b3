/* Group inference (lib/rig/infer_groups.c): on a copy of the built-in face without its groups,
 * the inferred groups against the ones the face paints for itself; the jaw never on the upper
 * lip; the fitted lid rotation laying the upper margin on the lower one; the sided masks; the
 * same weights after any move, turn and scale; the MediaPipe canonical face; the lid corrective
 * on Keith Waters' face; the failures. */
#define FM_EXPERIMENTAL /* fm_waters_load_face */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "fm_test.h"

#include "constants.h"
#include "face_frame.h"
#include "infer_groups.h"
#include "mesh.h"
#include "rig_report.h"

static const char FN[] = "fm_test";

#if defined(__has_feature)
#if __has_feature(address_sanitizer)
#define FM_TEST_ASAN 1
#endif
#endif
#ifndef FM_TEST_ASAN
#define FM_TEST_ASAN 0
#endif

/* The library's malloc hooks, resolved as the internal calls take them. */
static const fm_allocator *heap(void)
{
    static fm_allocator a;
    fm__allocator_resolve(NULL, &a);
    return &a;
}

/* ---- meshes, frames, landmarks ------------------------------------------------------------- */

/* A copy of mesh with positions xyz (NULL: its own), no groups, and the landmarks given (NULL:
 * the mesh's own); polygons with drop[p] set are left out. */
static fm_mesh *bare_copy_with(const fm_mesh *mesh, const float *xyz, const unsigned char *drop,
                               const fm_landmark_desc *landmarks, uint32_t landmark_count,
                               const fm_vertex_group_desc *groups, uint32_t group_count)
{
    fm_test_mesh_copy c;
    fm_test_mesh_copy_open(&c, mesh);
    uint32_t kept = 0, at = 0;
    for (uint32_t p = 0; p < mesh->polygon_count; p++) {
        if (drop && drop[p])
            continue;
        uint32_t first = mesh->polygon_first[p], k = mesh->polygon_first[p + 1] - first;
        c.polygon_sizes[kept++] = k;
        memcpy(c.indices + at, mesh->indices + first, k * sizeof *c.indices);
        at += k;
    }
    if (xyz)
        c.desc.positions = xyz;
    c.desc.polygon_count = kept;
    c.desc.index_count = at;
    c.desc.corner_uvs = NULL;
    if (landmarks) {
        c.desc.landmarks = landmarks;
        c.desc.landmark_count = landmark_count;
    }
    c.desc.groups = groups;
    c.desc.group_count = group_count;
    fm_mesh *out = fm_test_mesh_copy_create(&c);
    fm_test_mesh_copy_close(&c);
    return out;
}

static fm_mesh *bare_copy(const fm_mesh *mesh, const float *xyz, const unsigned char *drop,
                          const fm_landmark_desc *landmarks, uint32_t landmark_count)
{
    return bare_copy_with(mesh, xyz, drop, landmarks, landmark_count, NULL, 0);
}

/* The landmarks of the mesh by name; absent ones UINT32_MAX (given 0, at 0). */
static void gather(const fm_mesh *mesh, fm__face_landmarks *lm)
{
    memset(lm, 0, sizeof *lm);
    for (int id = 0; id < FM__LM_COUNT; id++) {
        uint32_t v;
        lm->vertex[id] = UINT32_MAX;
        if (fm_mesh_find_landmark(mesh, fm__landmark_name((fm__landmark_id)id), &v) != FM_OK)
            continue;
        lm->vertex[id] = v;
        lm->given[id] = 1;
        lm->at[id][0] = mesh->x[v];
        lm->at[id][1] = mesh->y[v];
        lm->at[id][2] = mesh->z[v];
    }
}

static void midpoint(const double a[3], const double b[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = 0.5 * (a[i] + b[i]);
}

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* The built-in face's frame, by hand: origin between the eye centres, the given axes (rows:
 * left, up, forward), the eye distance as the unit. */
static void eye_frame(const fm__face_landmarks *lm, const double axes[3][3], fm__face_frame *f)
{
    midpoint(lm->at[FM__LM_EYE_CENTRE_L], lm->at[FM__LM_EYE_CENTRE_R], f->origin);
    memcpy(f->axis, axes, sizeof f->axis);
    f->scale = dist3(lm->at[FM__LM_EYE_CENTRE_L], lm->at[FM__LM_EYE_CENTRE_R]);
}

static void normalise(double v[3])
{
    double l = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    for (int i = 0; i < 3; i++)
        v[i] /= l;
}

/* A frame from landmarks alone, as the design's section 2 builds it (for a mesh without eye
 * centres): left from the paired corners, up from the mouth to the eyes turned by the head's
 * tilt, eye centres in front of the corners' midpoints. Fills the eye centres into lm. */
static void landmark_frame(fm__face_landmarks *lm, fm__face_frame *f)
{
    static const int PAIRS[3] = {FM__LM_EYE_INNER_L, FM__LM_EYE_OUTER_L, FM__LM_MOUTH_CORNER_L};
    double L[3] = {0, 0, 0}, e[2][3], o[3], m[3], u0[3], f0[3], U[3], F[3];
    for (int p = 0; p < 3; p++)
        for (int i = 0; i < 3; i++)
            L[i] += lm->at[PAIRS[p]][i] - lm->at[PAIRS[p] + 1][i];
    normalise(L);
    for (int k = 0; k < 2; k++)
        midpoint(lm->at[FM__LM_EYE_INNER_L + k], lm->at[FM__LM_EYE_OUTER_L + k], e[k]);
    midpoint(e[0], e[1], o);
    midpoint(lm->at[FM__LM_MOUTH_CORNER_L], lm->at[FM__LM_MOUTH_CORNER_R], m);
    double d[3] = {o[0] - m[0], o[1] - m[1], o[2] - m[2]};
    double dl = d[0] * L[0] + d[1] * L[1] + d[2] * L[2];
    for (int i = 0; i < 3; i++)
        u0[i] = d[i] - dl * L[i];
    normalise(u0);
    f0[0] = L[1] * u0[2] - L[2] * u0[1];
    f0[1] = L[2] * u0[0] - L[0] * u0[2];
    f0[2] = L[0] * u0[1] - L[1] * u0[0];
    const double tau = 0.22452793251626493;
    for (int i = 0; i < 3; i++) {
        U[i] = cos(tau) * u0[i] + sin(tau) * f0[i];
        F[i] = cos(tau) * f0[i] - sin(tau) * u0[i];
    }
    double s = dist3(e[0], e[1]);
    for (int k = 0; k < 2; k++) {
        for (int i = 0; i < 3; i++)
            lm->at[FM__LM_EYE_CENTRE_L + k][i] = e[k][i] + 0.032 * s * F[i];
        lm->vertex[FM__LM_EYE_CENTRE_L + k] = UINT32_MAX;
    }
    const double axes[3][3] = {{L[0], L[1], L[2]}, {U[0], U[1], U[2]}, {F[0], F[1], F[2]}};
    eye_frame(lm, axes, f);
}

static const double WORLD[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

/* The group's weights, dense (0 where absent); 0 when the list has no such group. */
static int dense(const fm__group_list *list, const char *name, uint32_t n, double *out)
{
    for (uint32_t v = 0; v < n; v++)
        out[v] = 0.0;
    for (uint32_t g = 0; g < list->count; g++)
        if (strcmp(list->groups[g].name, name) == 0) {
            for (uint32_t i = 0; i < list->groups[g].count; i++)
                out[list->groups[g].vertices[i]] = list->groups[g].weights[i];
            return 1;
        }
    return 0;
}

static double painted(const fm_mesh *mesh, const char *name, uint32_t v)
{
    return fm__group_weight(&mesh->groups[fm_test_group(mesh, name)], v);
}

/* Infers the groups of mesh in frame f (landmarks lm); fails the test on an error. */
static void infer(const fm_mesh *mesh, const fm__face_frame *f, const fm__face_landmarks *lm,
                  fm__group_list *list, fm__report *report)
{
    fm_error err;
    fm__report_init(report);
    fm_result r = fm__infer_groups(mesh, f, lm, heap(), list, report, &err, FN);
    if (r != FM_OK)
        fail_msg("fm__infer_groups: %s", err.message);
}

static double seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* The built-in face at `detail`, its bare copy, landmarks and frame. */
typedef struct builtin_case {
    fm_mesh *face, *bare;
    fm__face_landmarks lm;
    fm__face_frame frame;
    fm__group_list list;
    fm__report report;
    uint32_t detail, n;
} builtin_case;

static void builtin_open(builtin_case *c, uint32_t detail)
{
    c->detail = detail;
    c->face = fm_test_builtin_face(detail);
    c->bare = bare_copy(c->face, NULL, NULL, NULL, 0);
    c->n = c->face->vertex_count;
    gather(c->bare, &c->lm);
    eye_frame(&c->lm, WORLD, &c->frame);
    infer(c->bare, &c->frame, &c->lm, &c->list, &c->report);
}

static void builtin_close(builtin_case *c)
{
    fm__group_list_free(heap(), &c->list);
    fm_mesh_destroy(c->bare);
    fm_mesh_destroy(c->face);
}

/* Runs check on the built-in face at each of details 1, 2 and 3. */
static void at_details_1_to_3(void (*check)(builtin_case *c))
{
    for (uint32_t detail = 1; detail <= 3; detail++) {
        builtin_case c;
        builtin_open(&c, detail);
        check(&c);
        builtin_close(&c);
    }
}

/* ---- the built-in face --------------------------------------------------------------------- */

/* The painted groups, and how near the inferred ones must come (mean |difference| over the
 * face's sheet, the painted skin). The formulas are the painted ones in eye distances, so the
 * surface-distance bands (lip rows, lid fade) are the only source of difference. Off the sheet
 * the two differ by design: the back of the head is joined to the face, so inference counts it
 * as skin, where the painted skin is the face alone (the muscles reach no further). */
static const struct {
    const char *name;
    double mean;
} PAINTED[] = {
    {"skin", 0.0},
    {"eyeball_l", 0.0},
    {"eyeball_r", 0.0},
    {"lips_upper", 0.01},
    {"lips_lower", 0.01},
    {"jaw", 0.01},
    {"maxilla", 0.01},
    {"eyelid_upper_l", 0.01},
    {"eyelid_upper_r", 0.01},
    {"eyelid_lower_l", 0.01},
    {"eyelid_lower_r", 0.01},
    {"skin_but_lid_margins", 0.03},
};

static void inferred_groups_agree_with_the_painted_ones_at(builtin_case *c)
{
    double *w = malloc(c->n * sizeof *w);
    assert_non_null(w);
    print_message("detail %u, %u vertices: mean |inferred - painted| over the face and eyes "
                  "(max, vertices differing by > 0.05)\n",
                  (unsigned)c->detail, (unsigned)c->n);
    for (size_t k = 0; k < COUNT_OF(PAINTED); k++) {
        assert_true(dense(&c->list, PAINTED[k].name, c->n, w));
        double sum = 0.0, worst = 0.0;
        uint32_t off = 0, sheet = 0;
        for (uint32_t v = 0; v < c->n; v++) {
            if (painted(c->face, "skin", v) <= 0.0 && painted(c->face, "eyeball_l", v) <= 0.0 &&
                painted(c->face, "eyeball_r", v) <= 0.0)
                continue;
            sheet++;
            double d = fabs(w[v] - painted(c->face, PAINTED[k].name, v));
            sum += d;
            worst = fmax(worst, d);
            off += d > 0.05;
        }
        print_message("  %-22s %.4f (%.3f, %u)\n", PAINTED[k].name, sum / sheet, worst,
                      (unsigned)off);
        assert_at_most(sum / sheet, PAINTED[k].mean);
    }
    free(w);
}

static void inferred_groups_agree_with_the_painted_ones(void **state)
{
    (void)state;
    at_details_1_to_3(inferred_groups_agree_with_the_painted_ones_at);
}

static void jaw_spares_the_upper_lip_and_holds_the_chin_at(builtin_case *c)
{
    double *jaw = malloc(c->n * sizeof *jaw);
    assert_non_null(jaw);
    assert_true(dense(&c->list, "jaw", c->n, jaw));
    uint32_t upper = 0;
    for (uint32_t v = 0; v < c->n; v++)
        if (painted(c->face, "lips_upper", v) > 0.0 && painted(c->face, "lips_lower", v) == 0.0) {
            assert_float_exact(jaw[v], 0.0);
            upper++;
        }
    assert_above(upper, 10);
    assert_float_exact(jaw[fm_test_landmark(c->face, "chin")], 1.0);
    assert_float_exact(jaw[fm_test_landmark(c->face, "lip_lower_mid")], 1.0);
    assert_float_exact(jaw[fm_test_landmark(c->face, "lip_upper_mid")], 0.0);
    assert_near(jaw[fm_test_landmark(c->face, "mouth_corner_l")], 0.5, 1e-6);
    assert_float_exact(jaw[fm_test_landmark(c->face, "forehead")], 0.0);
    free(jaw);
}

static void jaw_spares_the_upper_lip_and_holds_the_chin(void **state)
{
    (void)state;
    at_details_1_to_3(jaw_spares_the_upper_lip_and_holds_the_chin_at);
}

/* p turned by angle about the line through pivot along the unit axis (Rodrigues). */
static void rotate(const double pivot[3], const double k[3], double angle, const double p[3],
                   double out[3])
{
    double v[3] = {p[0] - pivot[0], p[1] - pivot[1], p[2] - pivot[2]};
    double kv = k[0] * v[0] + k[1] * v[1] + k[2] * v[2];
    double x[3] = {k[1] * v[2] - k[2] * v[1], k[2] * v[0] - k[0] * v[2], k[0] * v[1] - k[1] * v[0]};
    double c = cos(angle), s = sin(angle);
    for (int i = 0; i < 3; i++)
        out[i] = pivot[i] + v[i] * c + x[i] * s + k[i] * kv * (1.0 - c);
}

static void lid_fit_lays_the_upper_margin_on_the_lower_at(builtin_case *c)
{
    float *rest = fm_test_positions(c->face);
    double *w = malloc(c->n * sizeof *w);
    assert_non_null(w);
    for (int side = 0; side < 2; side++) {
        const fm__lid_fit *fit = &c->list.lid[side];
        assert_true(fit->valid);
        /* The built-in's lids turn about the x axis; the centre's depth is loose (any
         * nearby one closes the lid), so the closure is near, not at, alpha0 + beta0. */
        assert_near(fit->axis[0], 1.0, 1e-12);
        assert_between(fit->closure, 0.6, 1.0);
        assert_true(dense(&c->list, side ? "eyelid_upper_r" : "eyelid_upper_l", c->n, w));
        uint32_t up[64], low[64];
        uint32_t pairs = fm_test_lid_margins(c->face, rest, side, up, low, 64);
        assert_above(pairs, 2);
        double rest_gap = 0.0, closed = 0.0;
        for (uint32_t i = 0; i < pairs; i++) {
            double p[3] = {rest[3 * up[i]], rest[3 * up[i] + 1], rest[3 * up[i] + 2]};
            double q[3] = {rest[3 * low[i]], rest[3 * low[i] + 1], rest[3 * low[i] + 2]}, r[3];
            rotate(fit->pivot, fit->axis, w[up[i]] * fit->closure, p, r);
            rest_gap = fmax(rest_gap, dist3(p, q));
            closed = fmax(closed, dist3(r, q));
        }
        print_message("detail %u eye %d: closure %.4f rad, closed gap %.2e of rest (fit says "
                      "%.2e)\n",
                      (unsigned)c->detail, side, fit->closure, closed / rest_gap, fit->closed_gap);
        assert_below(closed, 0.1 * rest_gap);
        assert_below(fit->closed_gap, 0.1);
        assert_near(fit->closed_gap, closed / rest_gap, 0.02);
        /* one rotation does: no corrective */
        assert_false(fit->corrected);
        assert_false(dense(&c->list, side ? "eyelid_fit_r" : "eyelid_fit_l", c->n, w));
    }
    free(w);
    free(rest);
}

static void lid_fit_lays_the_upper_margin_on_the_lower(void **state)
{
    (void)state;
    at_details_1_to_3(lid_fit_lays_the_upper_margin_on_the_lower_at);
}

static void sided_masks_add_up_to_the_mask_and_split_at_the_mid_plane(void **state)
{
    (void)state;
    builtin_case c;
    builtin_open(&c, 2);
    static const char *const MASKS[4] = {"skin", "maxilla", "jaw", "skin_but_lid_margins"};
    double *m = malloc(3 * c.n * sizeof *m), *l = m + c.n, *r = l + c.n;
    assert_non_null(m);
    for (int k = 0; k < 4; k++) {
        char name[64];
        assert_true(dense(&c.list, MASKS[k], c.n, m));
        snprintf(name, sizeof name, "%s_l", MASKS[k]);
        assert_true(dense(&c.list, name, c.n, l));
        snprintf(name, sizeof name, "%s_r", MASKS[k]);
        assert_true(dense(&c.list, name, c.n, r));
        for (uint32_t v = 0; v < c.n; v++) {
            double x = c.bare->x[v] / c.frame.scale;
            assert_near(l[v] + r[v], m[v], 1e-6);
            if (x == 0.0)
                assert_near(l[v], 0.5 * m[v], 1e-7);
            if (x >= 0.02)
                assert_float_exact(r[v], 0.0);
            if (x <= -0.02)
                assert_float_exact(l[v], 0.0);
        }
    }
    free(m);
    builtin_close(&c);
}

static void groups_the_mesh_has_are_kept_and_only_the_sided_masks_added(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(2);
    fm__face_landmarks lm;
    fm__face_frame frame;
    fm__group_list list;
    fm__report report;
    gather(face, &lm);
    eye_frame(&lm, WORLD, &frame);
    infer(face, &frame, &lm, &list, &report);
    assert_int_equal(list.count, 8);
    assert_false(list.lid[0].valid);
    assert_false(list.lid[1].valid);
    double *w = malloc(face->vertex_count * sizeof *w);
    assert_non_null(w);
    assert_true(dense(&list, "jaw_l", face->vertex_count, w));
    uint32_t chin = fm_test_landmark(face, "chin");
    assert_near(w[chin], 0.5 * painted(face, "jaw", chin), 1e-7);
    assert_non_null(strstr(report.text, "inferred group skin_l: "));
    assert_null(strstr(report.text, "inferred group jaw:"));
    free(w);
    fm__group_list_free(heap(), &list);
    fm_mesh_destroy(face);
}

static void report_names_every_inferred_group_with_its_size(void **state)
{
    (void)state;
    builtin_case c;
    builtin_open(&c, 2);
    assert_int_equal(c.list.count, 20);
    for (uint32_t g = 0; g < c.list.count; g++) {
        char line[96];
        snprintf(line, sizeof line, "inferred group %s: %u vertices\n", c.list.groups[g].name,
                 (unsigned)c.list.groups[g].count);
        assert_non_null(strstr(c.report.text, line));
    }
    assert_int_equal(c.report.warnings, 0);
    builtin_close(&c);
}

/* ---- equivariance -------------------------------------------------------------------------- */

static void inferred_groups_follow_any_move_turn_and_scale(void **state)
{
    (void)state;
    builtin_case c;
    builtin_open(&c, 2);
    double *a = malloc(2 * c.n * sizeof *a), *b = a + c.n;
    assert_non_null(a);
    static const double SCALES[3] = {1e-3, 1.0, 1e3};
    uint32_t seed = 11;
    double worst = 0.0, worst_lid = 0.0;
    for (int s = 0; s < 3; s++) {
        for (int turn = 0; turn < 3; turn++) {
            /* a few eye distances away */
            fm_test_similarity m = fm_test_random_similarity(&seed, SCALES[s], 3.0, 0.064);
            fm_mesh *mesh = fm_test_transformed_copy(c.bare, &m, 0);
            fm__face_landmarks lm;
            fm__face_frame frame;
            fm__group_list list;
            fm__report report;
            gather(mesh, &lm);
            /* the face's axes turned: the columns of the rotation */
            const double axes[3][3] = {{m.r[0][0], m.r[1][0], m.r[2][0]},
                                       {m.r[0][1], m.r[1][1], m.r[2][1]},
                                       {m.r[0][2], m.r[1][2], m.r[2][2]}};
            eye_frame(&lm, axes, &frame);
            infer(mesh, &frame, &lm, &list, &report);
            assert_int_equal(list.count, c.list.count);
            for (uint32_t g = 0; g < list.count; g++) {
                assert_string_equal(list.groups[g].name, c.list.groups[g].name);
                dense(&c.list, c.list.groups[g].name, c.n, a);
                dense(&list, c.list.groups[g].name, c.n, b);
                for (uint32_t v = 0; v < c.n; v++)
                    worst = fmax(worst, fabs(a[v] - b[v]));
            }
            for (int e = 0; e < 2; e++) {
                double p0[3], p1[3];
                fm__frame_local(&c.frame, c.list.lid[e].pivot, p0);
                fm__frame_local(&frame, list.lid[e].pivot, p1);
                worst_lid = fmax(worst_lid, dist3(p0, p1));
                worst_lid = fmax(worst_lid, fabs(c.list.lid[e].closure - list.lid[e].closure));
            }
            fm__group_list_free(heap(), &list);
            fm_mesh_destroy(mesh);
        }
    }
    print_message("largest weight difference %.2e, lid pivot / closure %.2e (eye distances, "
                  "radians)\n",
                  worst, worst_lid);
    assert_below(worst, 1e-5);
    assert_below(worst_lid, 1e-5);
    free(a);
    builtin_close(&c);
}

/* ---- the MediaPipe canonical face ---------------------------------------------------------- */

static const fm_landmark_desc MEDIAPIPE[] = {
    {"mouth_corner_l", 291},
    {"mouth_corner_r", 61},
    {"lip_upper_mid", 13},
    {"lip_lower_mid", 14},
    {"nose_tip", 1},
    {"chin", 152},
    {"eye_inner_l", 362},
    {"eye_inner_r", 133},
    {"eye_outer_l", 263},
    {"eye_outer_r", 33},
    {"eyelid_upper_mid_l", 386},
    {"eyelid_upper_mid_r", 159},
    {"eyelid_lower_mid_l", 374},
    {"eyelid_lower_mid_r", 145},
    {"brow_inner_l", 336},
    {"brow_inner_r", 107},
    {"brow_outer_l", 300},
    {"brow_outer_r", 70},
    {"nose_bridge", 168},
    {"forehead", 10},
};

/* MediaPipe's inner lip and eye contours, whose triangles bridge the slits. */
static const uint32_t INNER_LIPS[] = {78,  191, 80, 81,  82, 13, 312, 311, 310, 415,
                                      308, 95,  88, 178, 87, 14, 317, 402, 318, 324};
static const uint32_t EYE_L[] = {263, 249, 390, 373, 374, 380, 381, 382,
                                 362, 466, 388, 387, 386, 385, 384, 398};
static const uint32_t EYE_R[] = {33,  7,   163, 144, 145, 153, 154, 155,
                                 133, 246, 161, 160, 159, 158, 157, 173};

static int listed(const uint32_t *list, size_t count, uint32_t v)
{
    for (size_t i = 0; i < count; i++)
        if (list[i] == v)
            return 1;
    return 0;
}

/* The canonical face with its bridging triangles dropped (all corners on one of the slit
 * contours; fm_mesh_prepare's job, done by hand here), its landmarks and frame. */
static fm_mesh *mediapipe_open(fm__face_landmarks *lm, fm__face_frame *frame)
{
    fm_mesh *raw = fm_test_mediapipe(0);
    unsigned char *drop = calloc(raw->polygon_count, 1);
    assert_non_null(drop);
    uint32_t dropped = 0;
    for (uint32_t p = 0; p < raw->polygon_count; p++) {
        int lips = 1, left = 1, right = 1;
        for (uint32_t i = raw->polygon_first[p]; i < raw->polygon_first[p + 1]; i++) {
            uint32_t v = raw->indices[i];
            lips &= listed(INNER_LIPS, COUNT_OF(INNER_LIPS), v);
            left &= listed(EYE_L, COUNT_OF(EYE_L), v);
            right &= listed(EYE_R, COUNT_OF(EYE_R), v);
        }
        drop[p] = (unsigned char)(lips || left || right);
        dropped += drop[p];
    }
    assert_int_equal(dropped, 18 + 14 + 14);
    fm_mesh *mesh = bare_copy(raw, NULL, drop, MEDIAPIPE, COUNT_OF(MEDIAPIPE));
    free(drop);
    fm_mesh_destroy(raw);
    gather(mesh, lm);
    landmark_frame(lm, frame);
    return mesh;
}

static void mediapipe_face_gets_a_jaw_lips_and_closing_lids(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm__face_landmarks lm;
    fm__face_frame frame;
    fm__group_list list;
    fm__report report;
    fm_mesh *mesh = mediapipe_open(&lm, &frame);
    uint32_t n = mesh->vertex_count;
    infer(mesh, &frame, &lm, &list, &report);
    print_message("%s", report.text);
    double *w = malloc(n * sizeof *w);
    assert_non_null(w);
    assert_true(dense(&list, "skin", n, w));
    for (uint32_t v = 0; v < n; v++)
        assert_float_exact(w[v], 1.0); /* one surface */
    assert_false(dense(&list, "eyeball_l", n, w));
    /* The jaw: the chin and the lower lip follow, the upper lip and the nose do not. */
    assert_true(dense(&list, "jaw", n, w));
    assert_float_exact(w[152], 1.0);
    assert_above(w[14], 0.95);      /* lower lip, inner */
    assert_above(w[17], 0.95);      /* lower lip, outer */
    assert_float_exact(w[13], 0.0); /* upper lip, inner */
    assert_float_exact(w[0], 0.0);  /* upper lip, outer */
    assert_float_exact(w[1], 0.0);  /* nose tip */
    assert_float_exact(w[10], 0.0); /* forehead */
    assert_true(dense(&list, "lips_upper", n, w));
    assert_float_exact(w[13], 1.0);
    assert_float_exact(w[14], 0.0);
    assert_true(dense(&list, "lips_lower", n, w));
    assert_float_exact(w[14], 1.0);
    assert_float_exact(w[13], 0.0);
    /* The lids: both fitted and closing; the mids fully weighted, the brows not at all. */
    static const uint32_t UP_MID[2] = {386, 159}, LOW_MID[2] = {374, 145}, BROW[2] = {336, 107};
    for (int e = 0; e < 2; e++) {
        const fm__lid_fit *fit = &list.lid[e];
        assert_true(fit->valid);
        print_message("eye %d: closure %.3f rad, predicted closed gap %.3f\n", e, fit->closure,
                      fit->closed_gap);
        assert_below(fit->closed_gap, 0.1);
        assert_false(fit->corrected); /* 2.6%: one rotation is enough */
        assert_false(dense(&list, e ? "eyelid_fit_r" : "eyelid_fit_l", n, w));
        assert_true(dense(&list, e ? "eyelid_upper_r" : "eyelid_upper_l", n, w));
        assert_float_exact(w[UP_MID[e]], 1.0);
        assert_float_exact(w[LOW_MID[e]], 0.0);
        assert_float_exact(w[BROW[e]], 0.0);
        /* the rotation lays the upper mid on the lower mid */
        double p[3] = {mesh->x[UP_MID[e]], mesh->y[UP_MID[e]], mesh->z[UP_MID[e]]}, r[3];
        double q[3] = {mesh->x[LOW_MID[e]], mesh->y[LOW_MID[e]], mesh->z[LOW_MID[e]]};
        rotate(fit->pivot, fit->axis, fit->closure, p, r);
        assert_below(dist3(r, q), 0.1 * dist3(p, q));
        assert_true(dense(&list, e ? "eyelid_lower_r" : "eyelid_lower_l", n, w));
        assert_float_exact(w[LOW_MID[e]], 1.0);
        assert_float_exact(w[UP_MID[e]], 0.0);
        assert_true(dense(&list, "skin_but_lid_margins", n, w));
        assert_float_exact(w[UP_MID[e]], 0.0);
        assert_float_exact(w[10], 1.0);
    }
    /* Sides from the landmark names: MediaPipe's +x is the subject's left. */
    assert_true(dense(&list, "skin_l", n, w));
    assert_float_exact(w[291], 1.0);
    assert_float_exact(w[61], 0.0);
    assert_near(w[1], 0.5, 0.02); /* the nose tip, on the mid-plane */
    assert_int_equal(report.warnings, 0);
    free(w);
    fm__group_list_free(heap(), &list);
    fm_mesh_destroy(mesh);
}

/* The seal's displacement of vertex v at activation 1 of the muscle (origin, pull, radius) with
 * mask weight w: the linear muscle's formula, in double. */
static void seal_move(const fm_mesh *mesh, const fm__lip_seal *s, const double pull[3], double w,
                      uint32_t v, double out[3])
{
    double p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
    double c = cos(0.5 * 3.14159265358979323846 * dist3(p, s->origin) / s->radius);
    for (int i = 0; i < 3; i++)
        out[i] = w * c * c * pull[i];
}

static const double ZERO[3] = {0.0, 0.0, 0.0};

static void mediapipe_lips_apart_get_the_seal_groups(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm__face_landmarks lm;
    fm__face_frame frame;
    fm__group_list list;
    fm__report report;
    fm_mesh *mesh = mediapipe_open(&lm, &frame);
    uint32_t n = mesh->vertex_count;
    infer(mesh, &frame, &lm, &list, &report);
    const fm__lip_seal *s = &list.seal;
    assert_true(s->valid);
    print_message("MediaPipe: lips %.4f eye distances apart at rest; seal radius %.3f, pull "
                  "%.4f eye distances\n",
                  s->rest_gap, s->radius / frame.scale, dist3(s->pull_upper, ZERO) / frame.scale);
    assert_above(s->rest_gap, 0.05);
    assert_non_null(strstr(report.text, "lips apart at rest"));
    /* The pulls are opposite, the upper one down the face and the lower one up. */
    double up = 0.0;
    for (int i = 0; i < 3; i++) {
        assert_near(s->pull_upper[i] + s->pull_lower[i], 0.0, 0.0);
        up += s->pull_upper[i] * frame.axis[1][i];
    }
    assert_below(up, 0.0);
    /* The origin between the lip mids. */
    double mids[3];
    midpoint(lm.at[FM__LM_LIP_UPPER_MID], lm.at[FM__LM_LIP_LOWER_MID], mids);
    assert_below(dist3(mids, s->origin), 1e-9 * frame.scale);
    double *w[2], *lip = malloc(n * sizeof *lip);
    w[0] = malloc(2 * n * sizeof *w[0]);
    assert_non_null(lip);
    assert_non_null(w[0]);
    w[1] = w[0] + n;
    assert_true(dense(&list, "lip_seal_upper", n, w[0]));
    assert_true(dense(&list, "lip_seal_lower", n, w[1]));
    /* Weights in [0, 1], reaching 1; only on the lip's own group, within the radius. */
    double largest = 0.0;
    for (int k = 0; k < 2; k++) {
        assert_true(dense(&list, k ? "lips_lower" : "lips_upper", n, lip));
        uint32_t members = 0;
        for (uint32_t v = 0; v < n; v++) {
            assert_true(w[k][v] >= 0.0 && w[k][v] <= 1.0);
            largest = fmax(largest, w[k][v]);
            if (w[k][v] > 0.0) {
                members++;
                assert_above(lip[v], 0.0);
                double p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
                assert_below(dist3(p, s->origin), s->radius);
            }
        }
        assert_above(members, 10);
    }
    assert_near(largest, 1.0, 1e-6);
    assert_float_exact(w[0][14], 0.0);
    assert_float_exact(w[1][13], 0.0);
    assert_float_exact(w[0][291], 0.0); /* the mouth corners stay */
    assert_float_exact(w[1][61], 0.0);
    /* At activation 1 the lip mids (partners at l = 0) meet along the pull: what is left of
     * their gap is its part across the pull, the same on both sides of the mouth. */
    double a[3], b[3], gap[3], len = 0.0, along = 0.0;
    seal_move(mesh, s, s->pull_upper, w[0][13], 13, a);
    seal_move(mesh, s, s->pull_lower, w[1][14], 14, b);
    double p13[3] = {mesh->x[13], mesh->y[13], mesh->z[13]};
    double p14[3] = {mesh->x[14], mesh->y[14], mesh->z[14]};
    for (int i = 0; i < 3; i++) {
        gap[i] = (p14[i] + b[i]) - (p13[i] + a[i]);
        len += s->pull_upper[i] * s->pull_upper[i];
    }
    for (int i = 0; i < 3; i++)
        along += gap[i] * s->pull_upper[i] / sqrt(len);
    print_message("lip mids at activation 1: %.2e eye distances apart along the pull, %.4f "
                  "across (rest %.4f)\n",
                  along / frame.scale, dist3(gap, ZERO) / frame.scale,
                  dist3(p13, p14) / frame.scale);
    assert_below(fabs(along), 1e-6 * frame.scale);
    assert_below(dist3(gap, ZERO), 0.12 * dist3(p13, p14));
    /* and each lip goes half way */
    assert_near(dist3(a, ZERO), dist3(b, ZERO), 1e-6 * frame.scale);
    /* Mirror pairs (MediaPipe's 312 / 82 upper, 317 / 87 lower) get the same weights. */
    assert_near(w[0][312], w[0][82], 1e-5);
    assert_near(w[1][317], w[1][87], 1e-5);
    free(w[0]);
    free(lip);
    fm__group_list_free(heap(), &list);

    /* A seal group the mesh has is kept: only the other one is inferred, and the seal stays. */
    static const uint32_t OWN_V[1] = {13};
    static const float OWN_W[1] = {0.5f};
    fm_vertex_group_desc own = {"lip_seal_upper", OWN_V, OWN_W, 1};
    fm_mesh *painted_mesh = bare_copy_with(mesh, NULL, NULL, NULL, 0, &own, 1);
    infer(painted_mesh, &frame, &lm, &list, &report);
    assert_true(list.seal.valid);
    double *x = malloc(n * sizeof *x);
    assert_non_null(x);
    assert_false(dense(&list, "lip_seal_upper", n, x));
    assert_true(dense(&list, "lip_seal_lower", n, x));
    free(x);
    fm__group_list_free(heap(), &list);
    fm_mesh_destroy(painted_mesh);
    fm_mesh_destroy(mesh);
}

/* ---- the lid corrective: Keith Waters' face ------------------------------------------------ */

/* Waters' geoface face (+x is the subject's left) and its landmarks. */
static const fm_landmark_desc WATERS[] = {
    {"mouth_corner_l", 18},      {"mouth_corner_r", 17},      {"lip_upper_mid", 175},
    {"lip_lower_mid", 0},        {"nose_tip", 224},           {"chin", 31},
    {"eye_inner_l", 455},        {"eye_inner_r", 452},        {"eye_outer_l", 467},
    {"eye_outer_r", 466},        {"eyelid_upper_mid_l", 461}, {"eyelid_upper_mid_r", 460},
    {"eyelid_lower_mid_l", 473}, {"eyelid_lower_mid_r", 472},
};

/* Its lid margins, [eye][upper, lower], corner to corner (the shortest edge paths through the
 * mids). */
static const uint32_t WATERS_MARGIN[2][2][8] = {
    {{455, 454, 457, 459, 461, 463, 465, 467}, {455, 477, 475, 473, 471, 469, 467}},
    {{452, 453, 456, 458, 460, 462, 464, 466}, {452, 476, 474, 472, 470, 468, 466}},
};
#define WATERS_UPPER 8u
#define WATERS_LOWER 7u

/* The distance from p to the polyline through the points q[0 .. count). */
static double to_polyline(const double p[3], double (*q)[3], uint32_t count)
{
    double best = HUGE_VAL;
    for (uint32_t j = 0; j + 1 < count; j++) {
        double ab[3], ap[3], aa = 0.0, t = 0.0, d = 0.0;
        for (int i = 0; i < 3; i++) {
            ab[i] = q[j + 1][i] - q[j][i];
            ap[i] = p[i] - q[j][i];
            aa += ab[i] * ab[i];
            t += ab[i] * ap[i];
        }
        t = fmin(1.0, fmax(0.0, aa > 0.0 ? t / aa : 0.0));
        for (int i = 0; i < 3; i++)
            d += (ap[i] - t * ab[i]) * (ap[i] - t * ab[i]);
        best = fmin(best, sqrt(d));
    }
    return best;
}

static void waters_lids_get_a_corrective_that_closes_them(void **state)
{
    (void)state;
    FM_REQUIRE_FACEDATA();
    fm_mesh *raw = NULL;
    fm_error err;
    if (fm_waters_load_face(fm_test_facedata(0, "waters/faceline.dat"),
                            fm_test_facedata(1, "waters/index.dat"), NULL, &raw, &err) != FM_OK)
        fail_msg("%s", err.message);
    fm_mesh *mesh = bare_copy(raw, NULL, NULL, WATERS, COUNT_OF(WATERS));
    fm_mesh_destroy(raw);
    fm__face_landmarks lm;
    fm__face_frame frame;
    fm__group_list list;
    fm__report report;
    gather(mesh, &lm);
    landmark_frame(&lm, &frame);
    infer(mesh, &frame, &lm, &list, &report);
    uint32_t n = mesh->vertex_count;
    double *up = malloc(n * sizeof *up), *fix = malloc(n * sizeof *fix);
    double *low = malloc(n * sizeof *low);
    assert_non_null(up);
    assert_non_null(fix);
    assert_non_null(low);
    for (int e = 0; e < 2; e++) {
        const fm__lid_fit *fit = &list.lid[e];
        const char *side = e ? "_r" : "_l";
        char name[32];
        assert_true(fit->valid);
        assert_true(fit->corrected);
        snprintf(name, sizeof name, "eyelid_upper%s", side);
        assert_true(dense(&list, name, n, up));
        snprintf(name, sizeof name, "eyelid_fit%s", side);
        assert_true(dense(&list, name, n, fix));
        snprintf(name, sizeof name, "eyelid_lower%s", side);
        assert_true(dense(&list, name, n, low));
        /* The corrective's weights: in [0, 1], reaching 1, none on the lower lid; its origin
         * on the rotation's axis. */
        double top = 0.0;
        for (uint32_t v = 0; v < n; v++) {
            assert_true(fix[v] >= 0.0 && fix[v] <= 1.0);
            top = fmax(top, fix[v]);
            if (fix[v] > 0.0)
                assert_float_exact(low[v], 0.0);
        }
        assert_near(top, 1.0, 1e-6);
        double o[3] = {fit->fit_origin[0] - fit->pivot[0], fit->fit_origin[1] - fit->pivot[1],
                       fit->fit_origin[2] - fit->pivot[2]};
        double along = o[0] * fit->axis[0] + o[1] * fit->axis[1] + o[2] * fit->axis[2];
        double off[3] = {o[0] - along * fit->axis[0], o[1] - along * fit->axis[1],
                         o[2] - along * fit->axis[2]};
        assert_below(sqrt(off[0] * off[0] + off[1] * off[1] + off[2] * off[2]),
                     1e-9 * frame.scale);
        /* The rotation by its weights, then the pull by its falloff and weights (as the muscles
         * do at activation 1), lay every upper margin vertex on the lower margin. */
        double lower[WATERS_LOWER][3], widest = 0.0, alone = 0.0, worst = 0.0;
        for (uint32_t j = 0; j < WATERS_LOWER; j++) {
            uint32_t v = WATERS_MARGIN[e][1][j];
            lower[j][0] = mesh->x[v];
            lower[j][1] = mesh->y[v];
            lower[j][2] = mesh->z[v];
        }
        for (uint32_t i = 1; i + 1 < WATERS_UPPER; i++) {
            uint32_t v = WATERS_MARGIN[e][0][i];
            double p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]}, r[3], d[3];
            rotate(fit->pivot, fit->axis, up[v] * fit->closure, p, r);
            alone = fmax(alone, to_polyline(r, lower, WATERS_LOWER));
            for (int k = 0; k < 3; k++)
                d[k] = p[k] - fit->fit_origin[k];
            double dist = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            double c = cos(0.5 * FM_PI * dist / fit->fit_radius), fall = c * c * fix[v];
            assert_below(dist, fit->fit_radius);
            for (int k = 0; k < 3; k++)
                r[k] += fall * fit->fit_pull[k];
            widest = fmax(widest, to_polyline(p, lower, WATERS_LOWER));
            worst = fmax(worst, to_polyline(r, lower, WATERS_LOWER));
        }
        print_message("eye %d: one rotation leaves %.1f%% of the rest gap; refitted, the "
                      "rotation alone %.1f%%, with the pull %.2f%% (predicted %.2f%%); pull "
                      "%.3f eye distances\n",
                      e, 100.0 * fit->closed_gap, 100.0 * alone / widest,
                      100.0 * worst / widest, 100.0 * fit->corrected_gap,
                      sqrt(fit->fit_pull[0] * fit->fit_pull[0] +
                           fit->fit_pull[1] * fit->fit_pull[1] +
                           fit->fit_pull[2] * fit->fit_pull[2]) /
                          frame.scale);
        assert_above(fit->closed_gap, 0.3);
        assert_below(fit->corrected_gap, 0.01);
        assert_below(worst, 0.01 * widest);
        assert_above(alone, 0.1 * widest); /* the pull is needed */
    }
    assert_non_null(strstr(report.text, "corrective muscle eyelid_fit_l"));
    assert_non_null(strstr(report.text, "corrective muscle eyelid_fit_r"));
    assert_null(strstr(report.text, "warning"));
    free(up);
    free(fix);
    free(low);
    fm__group_list_free(heap(), &list);
    fm_mesh_destroy(mesh);
}

static void lips_touching_at_rest_get_no_seal_at(builtin_case *c)
{
    assert_false(c->list.seal.valid);
    double *w = malloc(c->n * sizeof *w);
    assert_non_null(w);
    assert_false(dense(&c->list, "lip_seal_upper", c->n, w));
    assert_false(dense(&c->list, "lip_seal_lower", c->n, w));
    assert_null(strstr(c->report.text, "lips apart"));
    free(w);
}

static void lips_touching_at_rest_get_no_seal(void **state)
{
    (void)state;
    at_details_1_to_3(lips_touching_at_rest_get_no_seal_at);
}

/* The best of ten runs, in milliseconds (the best: other work on the machine only adds). */
static double best_ms(const fm_mesh *mesh, const fm__face_frame *frame,
                      const fm__face_landmarks *lm)
{
    double best = HUGE_VAL;
    fm__group_list list;
    fm__report report;
    for (int i = 0; i < 10; i++) {
        double t0 = seconds();
        infer(mesh, frame, lm, &list, &report);
        best = fmin(best, (seconds() - t0) * 1e3);
        fm__group_list_free(heap(), &list);
    }
    return best;
}

static void inference_takes_well_under_10_ms(void **state)
{
    (void)state;
    builtin_case c;
    builtin_open(&c, 3);
    double builtin_ms = best_ms(c.bare, &c.frame, &c.lm), mediapipe_ms = 0.0;
    if (fm_test_have_facedata()) {
        fm__face_landmarks lm;
        fm__face_frame frame;
        fm_mesh *mesh = mediapipe_open(&lm, &frame);
        mediapipe_ms = best_ms(mesh, &frame, &lm);
        fm_mesh_destroy(mesh);
    }
    print_message("built-in face, %u vertices: %.3f ms; MediaPipe: %.3f ms\n", (unsigned)c.n,
                  builtin_ms, mediapipe_ms);
    builtin_close(&c);
    /* A release build takes under 2 ms for both, an unoptimised one about 5: the 10 ms bound
     * holds for optimised native builds; sanitised or emulated ones only get a sanity bound. */
    double bound = 10.0;
#if !defined(__OPTIMIZE__) || defined(__SANITIZE_ADDRESS__) || FM_TEST_ASAN
    bound = 1000.0;
#endif
    if (getenv("FM_TEST_NO_THREADS")) /* under qemu-user */
        bound = 1000.0;
    assert_below(builtin_ms + mediapipe_ms, bound);
}

/* ---- without lid geometry, and the failures ------------------------------------------------ */

static void an_eye_without_lid_geometry_gets_no_lid_and_a_warning(void **state)
{
    (void)state;
    fm_mesh *face = fm_test_builtin_face(2);
    fm_mesh *bare = bare_copy(face, NULL, NULL, NULL, 0);
    fm__face_landmarks lm;
    fm__face_frame frame;
    fm__group_list list;
    fm__report report;
    gather(bare, &lm);
    eye_frame(&lm, WORLD, &frame);
    /* the lower lid mid on the upper margin: the margins meet, there is no lid to close */
    lm.vertex[FM__LM_EYELID_LOWER_MID_L] = lm.vertex[FM__LM_EYELID_UPPER_MID_L];
    infer(bare, &frame, &lm, &list, &report);
    assert_false(list.lid[0].valid);
    assert_true(list.lid[1].valid);
    double *w = malloc(face->vertex_count * sizeof *w);
    assert_non_null(w);
    assert_false(dense(&list, "eyelid_upper_l", face->vertex_count, w));
    assert_true(dense(&list, "eyelid_upper_r", face->vertex_count, w));
    if (report.warnings != 1)
        fail_msg("expected one warning in:\n%s", report.text);
    assert_non_null(strstr(report.text, "warning: the left eye has no lid geometry"));
    free(w);
    fm__group_list_free(heap(), &list);
    fm_mesh_destroy(bare);
    fm_mesh_destroy(face);
}

static void every_failed_allocation_fails_cleanly(void **state)
{
    (void)state;
    builtin_case c;
    builtin_open(&c, 1);
    for (long k = 1; k <= 2; k++) {
        fm_test_alloc ta;
        fm_test_alloc_init(&ta, k);
        fm_allocator a;
        fm__allocator_resolve(&ta.hooks, &a);
        fm__group_list list;
        fm__report report;
        fm_error err;
        fm__report_init(&report);
        assert_int_equal(fm__infer_groups(c.bare, &c.frame, &c.lm, &a, &list, &report, &err, FN),
                         FM_ERR_OUT_OF_MEMORY);
        assert_non_null(strstr(err.message, "fm_test: out of memory"));
        assert_null(list.groups);
        assert_int_equal(list.count, 0);
        assert_int_equal(report.length, 0);
        assert_int_equal(ta.live_blocks, 0);
    }
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_allocator a;
    fm__allocator_resolve(&ta.hooks, &a);
    fm__group_list list;
    fm__report report;
    fm__report_init(&report);
    assert_int_equal(fm__infer_groups(c.bare, &c.frame, &c.lm, &a, &list, &report, NULL, FN),
                     FM_OK);
    assert_int_equal(ta.live_blocks, 1); /* the list, nothing else */
    fm__group_list_free(&a, &list);
    assert_int_equal(ta.live_blocks, 0);
    builtin_close(&c);
}

static void expect_range(const fm_mesh *mesh, const fm__face_frame *frame,
                         const fm__face_landmarks *lm, const char *says)
{
    fm__group_list list;
    fm__report report;
    fm_error err;
    fm__report_init(&report);
    assert_int_equal(fm__infer_groups(mesh, frame, lm, heap(), &list, &report, &err, FN),
                     FM_ERR_RANGE);
    if (!strstr(err.message, says))
        fail_msg("expected \"%s\" in \"%s\"", says, err.message);
    assert_null(list.groups);
    assert_int_equal(report.length, 0);
}

static void landmarks_off_the_surface_or_mirrored_are_range_errors(void **state)
{
    (void)state;
    builtin_case c;
    builtin_open(&c, 1);
    fm__face_landmarks lm = c.lm;
    lm.vertex[FM__LM_EYE_INNER_L] = lm.vertex[FM__LM_EYE_CENTRE_L]; /* on the eyeball */
    expect_range(c.bare, &c.frame, &lm,
                 "fm_test: the landmarks are not on one connected surface (mouth_corner_l and "
                 "eye_inner_l)");
    lm = c.lm;
    for (int i = 0; i < 3; i++) { /* corners swapped */
        lm.at[FM__LM_MOUTH_CORNER_L][i] = c.lm.at[FM__LM_MOUTH_CORNER_R][i];
        lm.at[FM__LM_MOUTH_CORNER_R][i] = c.lm.at[FM__LM_MOUTH_CORNER_L][i];
    }
    expect_range(c.bare, &c.frame, &lm, "the mouth corners do not span the mouth");
    /* a mesh whose skin group is empty */
    fm_vertex_group_desc skin = {"skin", NULL, NULL, 0};
    fm_mesh *empty = bare_copy_with(c.face, NULL, NULL, NULL, 0, &skin, 1);
    expect_range(empty, &c.frame, &c.lm, "fm_test: no vertex is skin");
    fm_mesh_destroy(empty);
    builtin_close(&c);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(inferred_groups_agree_with_the_painted_ones),
        cmocka_unit_test(jaw_spares_the_upper_lip_and_holds_the_chin),
        cmocka_unit_test(lid_fit_lays_the_upper_margin_on_the_lower),
        cmocka_unit_test(sided_masks_add_up_to_the_mask_and_split_at_the_mid_plane),
        cmocka_unit_test(groups_the_mesh_has_are_kept_and_only_the_sided_masks_added),
        cmocka_unit_test(report_names_every_inferred_group_with_its_size),
        cmocka_unit_test(inferred_groups_follow_any_move_turn_and_scale),
        cmocka_unit_test(mediapipe_face_gets_a_jaw_lips_and_closing_lids),
        cmocka_unit_test(mediapipe_lips_apart_get_the_seal_groups),
        cmocka_unit_test(lips_touching_at_rest_get_no_seal),
        cmocka_unit_test(waters_lids_get_a_corrective_that_closes_them),
        cmocka_unit_test(inference_takes_well_under_10_ms),
        cmocka_unit_test(an_eye_without_lid_geometry_gets_no_lid_and_a_warning),
        cmocka_unit_test(every_failed_allocation_fails_cleanly),
        cmocka_unit_test(landmarks_off_the_surface_or_mirrored_are_range_errors),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
