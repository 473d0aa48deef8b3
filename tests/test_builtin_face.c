/* The built-in face (lib/mesh/builtin_face.c): sizes, determinism, the descriptor's checks, exact
 * mirror symmetry of positions, groups and polygons, the documented groups and landmarks and
 * where they sit, the slits of the mouth and eyes, the orientation of the polygons, and the parts
 * behind the skin (eyeballs, teeth, tongue, mouth cavity, back of the head) and where they lie. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

static const char *const GROUPS[] = {
    "lips_upper",
    "lips_lower",
    "jaw",
    "maxilla",
    "skin",
    "chin",
    "nose",
    "forehead",
    "eyelid_upper_l",
    "eyelid_upper_r",
    "eyelid_lower_l",
    "eyelid_lower_r",
    "brow_l",
    "brow_r",
    "cheek_l",
    "cheek_r",
    "eyeball_l",
    "eyeball_r",
    "skin_but_lid_margins",
    "teeth_upper",
    "teeth_lower",
    "tongue",
    "mouth_cavity",
    "head_back",
    "jaw_bone",
    "eye_socket_l",
    "eye_socket_r",
};
#define GROUP_COUNT (sizeof GROUPS / sizeof GROUPS[0])

static const char *const LANDMARKS[] = {
    "mouth_corner_l",     "mouth_corner_r",     "lip_upper_mid",
    "lip_lower_mid",      "nose_tip",           "chin",
    "eye_inner_l",        "eye_inner_r",        "eye_outer_l",
    "eye_outer_r",        "eye_centre_l",       "eye_centre_r",
    "eyelid_upper_mid_l", "eyelid_upper_mid_r", "eyelid_lower_mid_l",
    "eyelid_lower_mid_r", "brow_inner_l",       "brow_inner_r",
    "brow_outer_l",       "brow_outer_r",       "forehead",
    "nose_bridge",        "teeth_upper_mid",    "teeth_lower_mid",
    "tongue_tip",
};
#define LANDMARK_COUNT (sizeof LANDMARKS / sizeof LANDMARKS[0])

/* The sided groups and landmarks' base names (each exists as _l and _r). */
static const char *const SIDED_GROUPS[] = {"eyelid_upper", "eyelid_lower", "brow",
                                           "cheek",        "eyeball",      "eye_socket"};
static const char *const CENTRE_GROUPS[] = {"skin",         "lips_upper",  "lips_lower",
                                            "jaw",          "maxilla",     "chin",
                                            "nose",         "forehead",    "skin_but_lid_margins",
                                            "teeth_upper",  "teeth_lower", "tongue",
                                            "mouth_cavity", "head_back",   "jaw_bone"};
static const char *const SIDED_LANDMARKS[] = {
    "mouth_corner",     "eye_inner",        "eye_outer",  "eye_centre",
    "eyelid_upper_mid", "eyelid_lower_mid", "brow_inner", "brow_outer"};
static const char *const CENTRE_LANDMARKS[] = {
    "lip_upper_mid", "lip_lower_mid",   "nose_tip",        "chin",      "forehead",
    "nose_bridge",   "teeth_upper_mid", "teeth_lower_mid", "tongue_tip"};

/* The parts behind the skin, in their order in the vertex list after it. */
static const char *const PARTS[] = {"eyeball_l", "eyeball_r",    "teeth_upper", "teeth_lower",
                                    "tongue",    "mouth_cavity", "head_back"};

/* The vertex counts the header documents for details 1, 2 and 3. */
static const uint32_t DOCUMENTED_VERTICES[3] = {1570, 2682, 3854};

/* ---- helpers ------------------------------------------------------------------------------ */

static uint32_t sided_landmark(const fm_mesh *mesh, const char *base, const char *suffix)
{
    char name[64];
    snprintf(name, sizeof name, "%s%s", base, suffix);
    return fm_test_landmark(mesh, name);
}

/* The weight of vertex v in group g, 0 when it is not a member. */
static float weight_in(const fm_mesh *mesh, uint32_t g, uint32_t v)
{
    fm_vertex_group_desc group = fm_test_group_at(mesh, g);
    for (uint32_t k = 0; k < group.count; k++)
        if (group.vertices[k] == v)
            return group.weights[k];
    return 0.0f;
}

static int member(const fm_mesh *mesh, uint32_t g, uint32_t v) { return weight_in(mesh, g, v) > 0; }

/* The pairs (a[k] < b[k]) of distinct vertices at the same rest position, into a[] and b[].
 * Returns the pair count; fails the test if there are more than max. */
static uint32_t coincident_pairs(const fm_mesh *mesh, const float *p, uint32_t *a, uint32_t *b,
                                 uint32_t max)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count, pairs = 0;
    for (uint32_t i = 0; i < n; i++)
        for (uint32_t j = i + 1; j < n; j++)
            if (memcmp(p + 3 * i, p + 3 * j, 3 * sizeof(float)) == 0) {
                assert_true(pairs < max);
                a[pairs] = i;
                b[pairs] = j;
                pairs++;
            }
    return pairs;
}

/* Room for the coincident vertices or lid margins of any detail (13 and 6 at detail 3). */
#define MAX_PAIRS 64

/* A check of the face at one detail: the mesh, its rest positions p and the detail. */
typedef void (*detail_check)(const fm_mesh *mesh, const float *p, uint32_t detail);

/* Runs check on the built-in face at each of details 1, 2 and 3. */
static void at_details_1_to_3(detail_check check)
{
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_mesh *mesh = fm_test_builtin_face(detail);
        float *p = fm_test_positions(mesh);
        check(mesh, p, detail);
        free(p);
        fm_mesh_destroy(mesh);
    }
}

static fm_landmark_desc landmark_at(const fm_mesh *mesh, uint32_t l)
{
    fm_landmark_desc lm = {NULL, 0};
    assert_int_equal(fm_mesh_get_landmark(mesh, l, &lm), FM_OK);
    return lm;
}

static void assert_meshes_identical(const fm_mesh *a, const fm_mesh *b)
{
    fm_mesh_info ia = fm_test_mesh_info(a), ib = fm_test_mesh_info(b);
    uint32_t n = ia.vertex_count;
    assert_int_equal(ib.vertex_count, n);
    assert_int_equal(ib.polygon_count, ia.polygon_count);
    assert_int_equal(ib.index_count, ia.index_count);
    float *pa = fm_test_positions(a), *pb = fm_test_positions(b);
    assert_memory_equal(pa, pb, sizeof(float) * 3 * n);
    assert_memory_equal(ia.indices, ib.indices, sizeof(uint32_t) * ia.index_count);
    assert_memory_equal(ia.polygon_first, ib.polygon_first,
                        sizeof(uint32_t) * ((size_t)ia.polygon_count + 1));
    assert_memory_equal(ia.corner_uvs, ib.corner_uvs, 2 * sizeof(float) * ia.index_count);
    assert_memory_equal(ia.bounds_min, ib.bounds_min, sizeof ia.bounds_min);
    assert_memory_equal(ia.bounds_max, ib.bounds_max, sizeof ia.bounds_max);
    assert_int_equal(ib.group_count, ia.group_count);
    for (uint32_t g = 0; g < ia.group_count; g++) {
        fm_vertex_group_desc ga = fm_test_group_at(a, g), gb = fm_test_group_at(b, g);
        assert_string_equal(ga.name, gb.name);
        assert_int_equal(gb.count, ga.count);
        if (ga.count) {
            assert_memory_equal(ga.vertices, gb.vertices, sizeof(uint32_t) * ga.count);
            assert_memory_equal(ga.weights, gb.weights, sizeof(float) * ga.count);
        }
    }
    assert_int_equal(ib.landmark_count, ia.landmark_count);
    for (uint32_t l = 0; l < ia.landmark_count; l++) {
        assert_string_equal(landmark_at(a, l).name, landmark_at(b, l).name);
        assert_int_equal(landmark_at(a, l).vertex, landmark_at(b, l).vertex);
    }
    free(pa);
    free(pb);
}

/* ---- geometry helpers for the parts behind the skin ------------------------------------------ */

/* The eyeball of a side (0 left): its centre, the midpoint of its front pole (the eye_centre
 * landmark) and its back pole (its vertex farthest from the front one), and its radius, half
 * their distance. */
static void eyeball_centre(const fm_mesh *mesh, const float *p, int side, double c[3], double *r)
{
    fm_vertex_group_desc eye =
        fm_test_group_at(mesh, fm_test_group(mesh, side ? "eyeball_r" : "eyeball_l"));
    const float *front = p + 3 * fm_test_landmark(mesh, side ? "eye_centre_r" : "eye_centre_l");
    double best = -1.0;
    const float *back = front;
    for (uint32_t k = 0; k < eye.count; k++) {
        const float *q = p + 3 * eye.vertices[k];
        double d = hypot(hypot(q[0] - front[0], q[1] - front[1]), q[2] - front[2]);
        if (d > best) {
            best = d;
            back = q;
        }
    }
    for (int i = 0; i < 3; i++)
        c[i] = 0.5 * ((double)front[i] + back[i]);
    *r = 0.5 * best;
}

static double distance3(const double a[3], const float *b)
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                (a[2] - b[2]) * (a[2] - b[2]));
}

/* Newell's normal of polygon q: its direction by the winding (counter-clockwise seen from its
 * front), its length twice the area. */
static void polygon_normal(const fm_mesh *mesh, const float *p, uint32_t q, double n[3])
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
    n[0] = n[1] = n[2] = 0.0;
    for (uint32_t i = 0; i < size; i++) {
        const float *a = p + 3 * info.indices[first + i];
        const float *b = p + 3 * info.indices[first + (i + 1) % size];
        n[0] += ((double)a[1] - b[1]) * ((double)a[2] + b[2]);
        n[1] += ((double)a[2] - b[2]) * ((double)a[0] + b[0]);
        n[2] += ((double)a[0] - b[0]) * ((double)a[1] + b[1]);
    }
}

static void polygon_centroid(const fm_mesh *mesh, const float *p, uint32_t q, double c[3])
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
    c[0] = c[1] = c[2] = 0.0;
    for (uint32_t i = 0; i < size; i++)
        for (int k = 0; k < 3; k++)
            c[k] += p[3 * info.indices[first + i] + k] / (double)size;
}

/* Per vertex: 0 for the skin, 1 + k for PARTS[k]. */
static unsigned char *vertex_parts(const fm_mesh *mesh)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    unsigned char *part = calloc(n, 1);
    assert_non_null(part);
    for (size_t k = 0; k < COUNT_OF(PARTS); k++) {
        fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, PARTS[k]));
        for (uint32_t i = 0; i < g.count; i++)
            part[g.vertices[i]] = (unsigned char)(1 + k);
    }
    return part;
}

/* Per polygon: the part of its corners (the skin only when all of them are skin: the first
 * ring of the back of the head reuses the skin's boundary). */
static unsigned char *polygon_parts(const fm_mesh *mesh)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    unsigned char *vp = vertex_parts(mesh), *part = calloc(info.polygon_count, 1);
    assert_non_null(part);
    for (uint32_t q = 0; q < info.polygon_count; q++)
        for (uint32_t i = info.polygon_first[q]; i < info.polygon_first[q + 1]; i++)
            part[q] = vp[info.indices[i]] > part[q] ? vp[info.indices[i]] : part[q];
    free(vp);
    return part;
}

enum { P_SKIN, P_EYEBALL_L, P_EYEBALL_R, P_TEETH_UPPER, P_TEETH_LOWER, P_TONGUE, P_CAVITY, P_HEAD };

/* The first polygon (among those with use[part] set) that the ray o + t d, t > 0, meets, as
 * triangles fanned from corner 0; its distance t and whether the ray meets its front side.
 * Returns 0 when it meets none. */
typedef struct ray_hit {
    double t;
    uint32_t polygon;
    int front;
} ray_hit;

static int first_hit(const fm_mesh *mesh, const float *p, const unsigned char *parts,
                     const int *use, const double o[3], const double d[3], ray_hit *hit)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    hit->t = INFINITY;
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        if (!use[parts[q]])
            continue;
        uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
        const float *a = p + 3 * info.indices[first];
        for (uint32_t i = 1; i + 1 < size; i++) {
            const float *b = p + 3 * info.indices[first + i];
            const float *c = p + 3 * info.indices[first + i + 1];
            /* Moller and Trumbore's test, in double */
            double e1[3], e2[3], s[3], h[3], qv[3];
            for (int k = 0; k < 3; k++) {
                e1[k] = (double)b[k] - a[k];
                e2[k] = (double)c[k] - a[k];
                s[k] = o[k] - a[k];
            }
            h[0] = d[1] * e2[2] - d[2] * e2[1];
            h[1] = d[2] * e2[0] - d[0] * e2[2];
            h[2] = d[0] * e2[1] - d[1] * e2[0];
            double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
            if (fabs(det) < 1e-18)
                continue;
            double u = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) / det;
            if (u < 0.0 || u > 1.0)
                continue;
            qv[0] = s[1] * e1[2] - s[2] * e1[1];
            qv[1] = s[2] * e1[0] - s[0] * e1[2];
            qv[2] = s[0] * e1[1] - s[1] * e1[0];
            double v = (d[0] * qv[0] + d[1] * qv[1] + d[2] * qv[2]) / det;
            if (v < 0.0 || u + v > 1.0)
                continue;
            double t = (e2[0] * qv[0] + e2[1] * qv[1] + e2[2] * qv[2]) / det;
            if (t > 0.0 && t < hit->t) {
                hit->t = t;
                hit->polygon = q;
                hit->front = det > 0.0; /* the ray sees a counter-clockwise triangle */
            }
        }
    }
    return hit->t < INFINITY;
}

/* The positions with the jaw open by `angle`: every vertex turned by angle times its jaw_bone
 * weight about the left axis through the default rig's jaw pivot (lib/rig/default_rig.c: the
 * nose tip plus (0, 0.23, -1.56) eye distances, on the mid-plane). */
static float *jaw_opened(const fm_mesh *mesh, const float *p, double angle)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *out = malloc(sizeof(float) * 3 * n);
    assert_non_null(out);
    memcpy(out, p, sizeof(float) * 3 * n);
    const float *tip = p + 3 * fm_test_landmark(mesh, "nose_tip");
    const float *el = p + 3 * fm_test_landmark(mesh, "eye_centre_l");
    const float *er = p + 3 * fm_test_landmark(mesh, "eye_centre_r");
    double eyes = hypot(hypot(el[0] - er[0], el[1] - er[1]), el[2] - er[2]);
    double py = tip[1] + 0.23 * eyes, pz = tip[2] - 1.56 * eyes;
    fm_vertex_group_desc jaw = fm_test_group_at(mesh, fm_test_group(mesh, "jaw_bone"));
    for (uint32_t k = 0; k < jaw.count; k++) {
        uint32_t v = jaw.vertices[k];
        double a = angle * jaw.weights[k], dy = p[3 * v + 1] - py, dz = p[3 * v + 2] - pz;
        out[3 * v + 1] = (float)(py + dy * cos(a) - dz * sin(a));
        out[3 * v + 2] = (float)(pz + dy * sin(a) + dz * cos(a));
    }
    return out;
}

/* ---- sizes, determinism, the descriptor ----------------------------------------------------- */

static void vertex_counts_grow_with_detail_within_1000_to_4000(void **state)
{
    (void)state;
    uint32_t previous = 0;
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_mesh *mesh = fm_test_builtin_face(detail);
        uint32_t n = fm_test_mesh_info(mesh).vertex_count;
        assert_in_range(n, 1000, 4000);
        assert_true(n > previous);
        assert_int_equal(n, DOCUMENTED_VERTICES[detail - 1]);
        assert_true(fm_test_mesh_info(mesh).polygon_count > 0);
        previous = n;
        fm_mesh_destroy(mesh);
    }
}

static void detail_0_is_detail_2_bit_for_bit(void **state)
{
    (void)state;
    fm_mesh *zero = fm_test_builtin_face(0), *two = fm_test_builtin_face(2);
    assert_meshes_identical(zero, two);
    fm_mesh_destroy(zero);
    fm_mesh_destroy(two);
}

static void same_detail_gives_the_same_mesh_twice_at(const fm_mesh *mesh, const float *p,
                                                     uint32_t detail)
{
    (void)p;
    fm_mesh *again = fm_test_builtin_face(detail);
    assert_meshes_identical(mesh, again);
    fm_mesh_destroy(again);
}

static void same_detail_gives_the_same_mesh_twice(void **state)
{
    (void)state;
    at_details_1_to_3(same_detail_gives_the_same_mesh_twice_at);
}

static void detail_above_3_and_bad_descriptors_are_rejected(void **state)
{
    (void)state;
    fm_mesh *sentinel = (fm_mesh *)(uintptr_t)0x1, *mesh;
    fm_error err;
    fm_builtin_face_desc d;
    const uint32_t details[] = {4, 17, UINT32_MAX};
    for (size_t i = 0; i < COUNT_OF(details); i++) {
        fm_builtin_face_desc_default(&d);
        d.detail = details[i];
        mesh = sentinel;
        assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_ERR_INVALID_ARG);
        assert_null(mesh);
        assert_int_equal(err.code, FM_ERR_INVALID_ARG);
        assert_non_null(strstr(err.message, "detail"));
    }
    const uint32_t sizes[] = {0, 3};
    for (size_t i = 0; i < COUNT_OF(sizes); i++) {
        fm_builtin_face_desc_default(&d);
        d.struct_size = sizes[i];
        mesh = sentinel;
        assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_ERR_INVALID_ARG);
        assert_null(mesh);
        assert_non_null(strstr(err.message, "fm_builtin_face_create: desc->struct_size is"));
    }
    fm_builtin_face_desc_default(&d);
    assert_int_equal(fm_builtin_face_create(&d, NULL, &err), FM_ERR_INVALID_ARG);
    assert_string_equal(err.message, "fm_builtin_face_create: out must not be NULL");
    assert_int_equal(fm_builtin_face_create(NULL, NULL, NULL), FM_ERR_INVALID_ARG);
}

static void null_desc_gives_the_default_detail_2_face(void **state)
{
    (void)state;
    fm_mesh *mesh = (fm_mesh *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_builtin_face_create(NULL, &mesh, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, DOCUMENTED_VERTICES[1]);
    fm_mesh *two = fm_test_builtin_face(2);
    assert_meshes_identical(mesh, two);
    fm_mesh_destroy(two);
    fm_mesh_destroy(mesh);
}

static void a_truncated_desc_takes_defaults_past_its_struct_size(void **state)
{
    (void)state;
    /* A caller that knows only detail: the allocator field behind struct_size is never read
     * (the counting allocator sees no call, and a garbage pointer does no harm). */
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_builtin_face_desc d;
    fm_builtin_face_desc_default(&d);
    d.struct_size = (uint32_t)offsetof(fm_builtin_face_desc, allocator);
    d.detail = 1;
    d.allocator = &ta.hooks;
    fm_mesh *mesh = NULL;
    fm_error err;
    assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_OK);
    assert_int_equal(ta.calls, 0);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, DOCUMENTED_VERTICES[0]);
    fm_mesh_destroy(mesh);
    d.allocator = (const fm_allocator *)(uintptr_t)0x10;
    assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_OK);
    fm_mesh_destroy(mesh);

    /* A struct_size inside detail: only whole fields are read, so detail takes its default. */
    d.struct_size = (uint32_t)offsetof(fm_builtin_face_desc, detail) + 2;
    assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, DOCUMENTED_VERTICES[1]);
    fm_mesh_destroy(mesh);
}

static void a_larger_desc_is_taken_only_with_a_zero_tail(void **state)
{
    (void)state;
    /* A descriptor from a newer header: this one's fields, then one this library lacks. */
    struct {
        fm_builtin_face_desc known;
        uint64_t future;
    } newer;
    memset(&newer, 0, sizeof newer);
    fm_builtin_face_desc_default(&newer.known);
    newer.known.struct_size = (uint32_t)sizeof newer;
    newer.known.detail = 3;
    fm_mesh *mesh = NULL;
    fm_error err;
    assert_int_equal(fm_builtin_face_create(&newer.known, &mesh, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, DOCUMENTED_VERTICES[2]);
    fm_mesh_destroy(mesh);
    newer.future = 1u << 20;
    mesh = (fm_mesh *)(uintptr_t)0x1;
    assert_int_equal(fm_builtin_face_create(&newer.known, &mesh, &err), FM_ERR_INVALID_ARG);
    assert_null(mesh);
    assert_int_equal(err.code, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_builtin_face_create: desc sets byte"));
}

/* The default face, made with `allocator` (an fm_test_make_fn). */
static fm_result make_default_face(void *ctx, const fm_allocator *allocator, void **made,
                                   fm_error *err)
{
    (void)ctx;
    fm_builtin_face_desc d;
    fm_builtin_face_desc_default(&d);
    d.allocator = allocator;
    fm_mesh *mesh = *made;
    fm_result r = fm_builtin_face_create(&d, &mesh, err);
    *made = mesh;
    return r;
}

static void create_fails_cleanly_when_any_allocation_fails(void **state)
{
    (void)state;
    fm_test_alloc ta;
    fm_error err;
    void *made;
    long n = fm_test_fail_each_allocation(&ta, 100, make_default_face, NULL, &made, &err);
    fm_mesh *mesh = made;
    assert_true(n > 1);                  /* at least one allocation was made to fail */
    assert_int_equal(ta.live_blocks, 1); /* the mesh itself, through the caller's hooks */
    /* The mesh made with the counting allocator is the default one. */
    fm_mesh *plain = fm_test_builtin_face(0);
    assert_meshes_identical(mesh, plain);
    fm_mesh_destroy(plain);
    fm_mesh_destroy(mesh);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
}

static void face_is_human_sized_in_metres_at(const fm_mesh *mesh, const float *p, uint32_t detail)
{
    (void)detail;
    (void)p;
    /* An adult head is about 0.15 m across and 0.2 m from the nose to the back; with a short
     * neck, 0.25 to 0.35 m tall. */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const float *lo = info.bounds_min, *hi = info.bounds_max;
    assert_between(hi[1] - lo[1], 0.25f, 0.35f);
    assert_between(hi[0] - lo[0], 0.12f, 0.20f);
    assert_between(hi[2] - lo[2], 0.18f, 0.28f);
    assert_true(lo[1] < 0.0f); /* the eye line y = 0 crosses the face */
    assert_true(hi[1] > 0.0f);
}

static void face_is_human_sized_in_metres(void **state)
{
    (void)state;
    at_details_1_to_3(face_is_human_sized_in_metres_at);
}

/* ---- symmetry ------------------------------------------------------------------------------- */

static void every_vertex_has_a_mirror_image_at_rest_at(const fm_mesh *mesh, const float *p,
                                                       uint32_t detail)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    /* The distance from each vertex's mirror point (-x, y, z) to the nearest vertex. */
    double worst = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        double best = INFINITY;
        for (uint32_t j = 0; j < n; j++) {
            double dx = (double)p[3 * j] + p[3 * i], dy = (double)p[3 * j + 1] - p[3 * i + 1];
            double dz = (double)p[3 * j + 2] - p[3 * i + 2];
            double d = sqrt(dx * dx + dy * dy + dz * dz);
            best = d < best ? d : best;
        }
        worst = best > worst ? best : worst;
    }
    if (worst != 0.0)
        print_message("detail %u: mirror error %.3g m\n", (unsigned)detail, worst);
    /* The bound of the issue, 1e-5 of the face's height; and in fact exact: the
     * generator computes every vertex from |x| and sets the sign last. */
    assert_true(worst < 1e-5 * fm_test_height(mesh));
    assert_float_exact(worst, 0.0);
    /* The mirror map (which also tells the coincident lip copies apart) is an involution. */
    uint32_t *map = fm_test_mirror_map(mesh, p);
    for (uint32_t i = 0; i < n; i++)
        assert_int_equal(map[map[i]], i);
    free(map);
}

static void every_vertex_has_a_mirror_image_at_rest(void **state)
{
    (void)state;
    at_details_1_to_3(every_vertex_has_a_mirror_image_at_rest_at);
}

static void sided_groups_are_mirror_images_and_centre_groups_their_own_at(const fm_mesh *mesh,
                                                                          const float *p,
                                                                          uint32_t detail)
{
    (void)detail;
    uint32_t *map = fm_test_mirror_map(mesh, p);
    for (size_t s = 0; s < COUNT_OF(SIDED_GROUPS) + COUNT_OF(CENTRE_GROUPS); s++) {
        int sided = s < COUNT_OF(SIDED_GROUPS);
        char l[64], r[64];
        if (sided) {
            snprintf(l, sizeof l, "%s_l", SIDED_GROUPS[s]);
            snprintf(r, sizeof r, "%s_r", SIDED_GROUPS[s]);
        } else {
            snprintf(l, sizeof l, "%s", CENTRE_GROUPS[s - COUNT_OF(SIDED_GROUPS)]);
            snprintf(r, sizeof r, "%s", l);
        }
        uint32_t gr = fm_test_group(mesh, r);
        fm_vertex_group_desc left = fm_test_group_at(mesh, fm_test_group(mesh, l));
        assert_int_equal(left.count, fm_test_group_at(mesh, gr).count);
        assert_true(left.count > 0);
        for (uint32_t k = 0; k < left.count; k++) {
            uint32_t v = left.vertices[k];
            /* The same weight, bit for bit, at the mirror image. */
            assert_float_exact(weight_in(mesh, gr, map[v]), left.weights[k]);
            if (sided) /* a left group lies on the subject's left, +x */
                assert_true(p[3 * v] > 0.0f);
        }
    }
    free(map);
}

static void sided_groups_are_mirror_images_and_centre_groups_their_own(void **state)
{
    (void)state;
    at_details_1_to_3(sided_groups_are_mirror_images_and_centre_groups_their_own_at);
}

/* A polygon's corners, sorted, padded with UINT32_MAX: a key that ignores the winding. */
typedef struct poly_key {
    uint32_t v[8];
    uint32_t index;
} poly_key;

static int compare_keys(const void *a, const void *b)
{
    const poly_key *x = a, *y = b;
    for (int i = 0; i < 8; i++)
        if (x->v[i] != y->v[i])
            return x->v[i] < y->v[i] ? -1 : 1;
    return 0;
}

static void make_key(poly_key *k, const uint32_t *corners, uint32_t size, const uint32_t *map)
{
    for (int i = 0; i < 8; i++)
        k->v[i] = UINT32_MAX;
    for (uint32_t i = 0; i < size; i++)
        k->v[i] = map ? map[corners[i]] : corners[i];
    for (uint32_t i = 1; i < size; i++) /* insertion sort of <= 8 corners */
        for (uint32_t j = i; j > 0 && k->v[j - 1] > k->v[j]; j--) {
            uint32_t t = k->v[j];
            k->v[j] = k->v[j - 1];
            k->v[j - 1] = t;
        }
}

static void polygons_are_mirror_images_with_reversed_winding_at(const fm_mesh *mesh, const float *p,
                                                                uint32_t detail)
{
    uint32_t *map = fm_test_mirror_map(mesh, p);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    uint32_t np = info.polygon_count;
    const uint32_t *idx = info.indices, *firsts = info.polygon_first;
    poly_key *keys = malloc(sizeof *keys * np);
    assert_non_null(keys);
    for (uint32_t q = 0; q < np; q++) {
        uint32_t first = firsts[q], size = firsts[q + 1] - first;
        assert_in_range(size, 3, 8);
        make_key(&keys[q], idx + first, size, NULL);
        keys[q].index = q;
    }
    qsort(keys, np, sizeof *keys, compare_keys);
    for (uint32_t q = 0; q < np; q++) {
        uint32_t first = firsts[q], size = firsts[q + 1] - first;
        poly_key want;
        make_key(&want, idx + first, size, map);
        const poly_key *hit = bsearch(&want, keys, np, sizeof *keys, compare_keys);
        if (!hit)
            print_message("detail %u: polygon %u has no mirror image\n", (unsigned)detail,
                          (unsigned)q);
        assert_non_null(hit);
        /* The image's corners run the other way round: corner 0 of q maps to some corner
         * s of the image, and q's corner i to the image's corner s - i. */
        uint32_t ifirst = firsts[hit->index], isize = firsts[hit->index + 1] - ifirst;
        assert_int_equal(isize, size);
        uint32_t s = 0;
        while (s < size && idx[ifirst + s] != map[idx[first]])
            s++;
        assert_true(s < size);
        for (uint32_t i = 0; i < size; i++)
            assert_int_equal(idx[ifirst + (s + size - i) % size], map[idx[first + i]]);
    }
    free(keys);
    free(map);
}

static void polygons_are_mirror_images_with_reversed_winding(void **state)
{
    (void)state;
    at_details_1_to_3(polygons_are_mirror_images_with_reversed_winding_at);
}

/* ---- groups and landmarks ------------------------------------------------------------------ */

static void required_groups_and_landmarks_exist(void **state)
{
    (void)state;
    for (uint32_t detail = 0; detail <= 3; detail++) {
        fm_mesh *mesh = fm_test_builtin_face(detail);
        for (size_t i = 0; i < GROUP_COUNT; i++)
            assert_true(fm_test_group_at(mesh, fm_test_group(mesh, GROUPS[i])).count > 0);
        for (size_t i = 0; i < LANDMARK_COUNT; i++)
            (void)fm_test_landmark(mesh, LANDMARKS[i]);
        fm_mesh_destroy(mesh);
    }
}

static void skin_and_parts_partition_the_vertices_at(const fm_mesh *mesh, const float *p,
                                                     uint32_t detail)
{
    (void)detail;
    (void)p;
    /* Header: every vertex is in the skin or in exactly one part behind it; "maxilla (1 - jaw
     * on the skin)". Each weight is a float rounded from a double, so jaw + maxilla is 1 within
     * an ulp or two of 1 (1.2e-7); 1e-6 allows that and nothing more. */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    uint32_t skin = fm_test_group(mesh, "skin"), jaw = fm_test_group(mesh, "jaw");
    uint32_t maxilla = fm_test_group(mesh, "maxilla"), parts[COUNT_OF(PARTS)];
    uint32_t total = fm_test_group_at(mesh, skin).count;
    for (size_t k = 0; k < COUNT_OF(PARTS); k++) {
        parts[k] = fm_test_group(mesh, PARTS[k]);
        total += fm_test_group_at(mesh, parts[k]).count;
    }
    assert_int_equal(total, n);
    for (uint32_t v = 0; v < n; v++) {
        int in = member(mesh, skin, v);
        for (size_t k = 0; k < COUNT_OF(PARTS); k++)
            in += member(mesh, parts[k], v);
        assert_int_equal(in, 1);
        if (member(mesh, skin, v)) {
            assert_float_exact(weight_in(mesh, skin, v), 1.0f);
            double sum = (double)weight_in(mesh, jaw, v) + weight_in(mesh, maxilla, v);
            assert_float_equal(sum, 1.0, 1e-6);
        } else {
            assert_false(member(mesh, jaw, v));
            assert_false(member(mesh, maxilla, v));
        }
    }
}

static void skin_and_parts_partition_the_vertices(void **state)
{
    (void)state;
    at_details_1_to_3(skin_and_parts_partition_the_vertices_at);
}

static void left_landmarks_are_at_positive_x_and_mirror_the_right_ones_at(const fm_mesh *mesh,
                                                                          const float *p,
                                                                          uint32_t detail)
{
    (void)detail;
    for (size_t i = 0; i < COUNT_OF(SIDED_LANDMARKS); i++) {
        uint32_t l = sided_landmark(mesh, SIDED_LANDMARKS[i], "_l");
        uint32_t r = sided_landmark(mesh, SIDED_LANDMARKS[i], "_r");
        assert_true(p[3 * l] > 0.0f);
        assert_float_exact(p[3 * r], -p[3 * l]);
        assert_float_exact(p[3 * r + 1], p[3 * l + 1]);
        assert_float_exact(p[3 * r + 2], p[3 * l + 2]);
    }
    for (size_t i = 0; i < COUNT_OF(CENTRE_LANDMARKS); i++)
        assert_float_exact(p[3 * fm_test_landmark(mesh, CENTRE_LANDMARKS[i])], 0.0f);
}

static void left_landmarks_are_at_positive_x_and_mirror_the_right_ones(void **state)
{
    (void)state;
    at_details_1_to_3(left_landmarks_are_at_positive_x_and_mirror_the_right_ones_at);
}

static void nose_tip_is_the_most_forward_skin_vertex_at(const fm_mesh *mesh, const float *p,
                                                        uint32_t detail)
{
    (void)detail;
    /* Of the centre line (x = 0) as the issue asks, and in fact of the whole skin. */
    uint32_t tip = fm_test_landmark(mesh, "nose_tip");
    fm_vertex_group_desc skin = fm_test_group_at(mesh, fm_test_group(mesh, "skin"));
    uint32_t centre = 0;
    for (uint32_t k = 0; k < skin.count; k++) {
        uint32_t v = skin.vertices[k];
        centre += p[3 * v] == 0.0f;
        assert_true(p[3 * v + 2] <= p[3 * tip + 2]);
    }
    assert_true(centre > 10); /* the centre line exists and was part of the check */
    assert_true(member(mesh, fm_test_group(mesh, "nose"), tip));
}

static void nose_tip_is_the_most_forward_skin_vertex(void **state)
{
    (void)state;
    at_details_1_to_3(nose_tip_is_the_most_forward_skin_vertex_at);
}

static float y_of(const fm_mesh *mesh, const float *p, const char *name)
{
    return p[3 * fm_test_landmark(mesh, name) + 1];
}

static void features_stack_from_mouth_to_nose_eyes_brows_and_forehead_at(const fm_mesh *mesh,
                                                                         const float *p,
                                                                         uint32_t detail)
{
    (void)detail;
    for (int side = 0; side < 2; side++) {
        const char *s = side ? "_r" : "_l";
        float mouth = p[3 * sided_landmark(mesh, "mouth_corner", s) + 1];
        float inner = p[3 * sided_landmark(mesh, "eye_inner", s) + 1];
        float outer = p[3 * sided_landmark(mesh, "eye_outer", s) + 1];
        float centre = p[3 * sided_landmark(mesh, "eye_centre", s) + 1];
        float lid_up = p[3 * sided_landmark(mesh, "eyelid_upper_mid", s) + 1];
        float lid_low = p[3 * sided_landmark(mesh, "eyelid_lower_mid", s) + 1];
        float brow_in = p[3 * sided_landmark(mesh, "brow_inner", s) + 1];
        float brow_out = p[3 * sided_landmark(mesh, "brow_outer", s) + 1];
        float tip = y_of(mesh, p, "nose_tip");
        assert_true(mouth < tip);
        assert_true(y_of(mesh, p, "lip_upper_mid") < tip);
        /* The eye line is y = 0: the corners and the eyeball's front lie on it (the
         * corners within 1 um, their lid latitude being 0 up to rounding). */
        assert_float_exact(centre, 0.0f);
        assert_float_equal(inner, 0.0, 1e-6);
        assert_float_equal(outer, 0.0, 1e-6);
        assert_true(tip < inner);
        assert_true(tip < centre);
        assert_between(centre, lid_low, lid_up);
        assert_true(lid_up < brow_in);
        assert_true(lid_up < brow_out);
        assert_true(brow_in < y_of(mesh, p, "forehead"));
        assert_true(brow_out < y_of(mesh, p, "forehead"));
        /* The inner eye corner is nearer the centre line than the outer one. */
        float xi = p[3 * sided_landmark(mesh, "eye_inner", s)];
        float xo = p[3 * sided_landmark(mesh, "eye_outer", s)];
        float xc = p[3 * sided_landmark(mesh, "eye_centre", s)];
        assert_between(fabsf(xc), fabsf(xi), fabsf(xo));
    }
    float bridge = y_of(mesh, p, "nose_bridge");
    assert_between(bridge, y_of(mesh, p, "nose_tip"), y_of(mesh, p, "brow_inner_l"));
}

static void features_stack_from_mouth_to_nose_eyes_brows_and_forehead(void **state)
{
    (void)state;
    at_details_1_to_3(features_stack_from_mouth_to_nose_eyes_brows_and_forehead_at);
}

static void chin_is_the_lowest_landmark_at(const fm_mesh *mesh, const float *p, uint32_t detail)
{
    (void)detail;
    float chin = y_of(mesh, p, "chin");
    for (size_t i = 0; i < LANDMARK_COUNT; i++)
        if (strcmp(LANDMARKS[i], "chin") != 0)
            assert_true(chin < y_of(mesh, p, LANDMARKS[i]));
    assert_true(member(mesh, fm_test_group(mesh, "chin"), fm_test_landmark(mesh, "chin")));
}

static void chin_is_the_lowest_landmark(void **state)
{
    (void)state;
    at_details_1_to_3(chin_is_the_lowest_landmark_at);
}

static void eye_centres_are_on_the_eyeballs_at(const fm_mesh *mesh, const float *p, uint32_t detail)
{
    (void)detail;
    (void)p;
    uint32_t left = fm_test_group(mesh, "eyeball_l"), right = fm_test_group(mesh, "eyeball_r");
    assert_true(member(mesh, left, fm_test_landmark(mesh, "eye_centre_l")));
    assert_true(member(mesh, right, fm_test_landmark(mesh, "eye_centre_r")));
}

static void eye_centres_are_on_the_eyeballs(void **state)
{
    (void)state;
    at_details_1_to_3(eye_centres_are_on_the_eyeballs_at);
}

/* ---- the slits ------------------------------------------------------------------------------ */

/* 1 when some polygon has both a and b among its corners. */
static int share_a_polygon(const fm_mesh *mesh, uint32_t a, uint32_t b)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const uint32_t *idx = info.indices;
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
        int ha = 0, hb = 0;
        for (uint32_t i = 0; i < size; i++) {
            ha |= idx[first + i] == a;
            hb |= idx[first + i] == b;
        }
        if (ha && hb)
            return 1;
    }
    return 0;
}

static void upper_and_lower_lip_are_separate_vertices_at_one_position_at(const fm_mesh *mesh,
                                                                         const float *p,
                                                                         uint32_t detail)
{
    (void)detail;
    uint32_t up = fm_test_landmark(mesh, "lip_upper_mid");
    uint32_t low = fm_test_landmark(mesh, "lip_lower_mid");
    assert_int_not_equal(up, low);
    assert_memory_equal(p + 3 * up, p + 3 * low, 3 * sizeof(float));
    assert_false(share_a_polygon(mesh, up, low));
    uint32_t gu = fm_test_group(mesh, "lips_upper"), gl = fm_test_group(mesh, "lips_lower");
    assert_true(member(mesh, gu, up));
    assert_false(member(mesh, gl, up));
    assert_true(member(mesh, gl, low));
    assert_false(member(mesh, gu, low));
    /* No polygon holds both an upper-lip-only and a lower-lip-only vertex. */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const uint32_t *idx = info.indices;
    unsigned char *cls = fm_test_lip_classes(mesh);
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
        int upper_only = 0, lower_only = 0;
        for (uint32_t i = 0; i < size; i++) {
            upper_only |= cls[idx[first + i]] == 1;
            lower_only |= cls[idx[first + i]] == 2;
        }
        assert_false(upper_only && lower_only);
    }
    /* The lower lip opens with the jaw, the upper one stays with the maxilla. */
    uint32_t jaw = fm_test_group(mesh, "jaw");
    assert_float_exact(weight_in(mesh, jaw, low), 1.0f);
    assert_float_exact(weight_in(mesh, jaw, up), 0.0f);
    free(cls);
}

static void upper_and_lower_lip_are_separate_vertices_at_one_position(void **state)
{
    (void)state;
    at_details_1_to_3(upper_and_lower_lip_are_separate_vertices_at_one_position_at);
}

static void no_polygon_joins_two_vertices_at_one_rest_position_at(const fm_mesh *mesh,
                                                                  const float *p, uint32_t detail)
{
    (void)detail;
    /* Coincident vertices are the two copies of a slit's vertex; a polygon using both would
     * bridge the slit (or be degenerate). */
    uint32_t a[MAX_PAIRS], b[MAX_PAIRS];
    uint32_t pairs = coincident_pairs(mesh, p, a, b, MAX_PAIRS);
    for (uint32_t k = 0; k < pairs; k++)
        assert_false(share_a_polygon(mesh, a[k], b[k]));
    assert_true(pairs > 0); /* the mouth's copies at least */
}

static void no_polygon_joins_two_vertices_at_one_rest_position(void **state)
{
    (void)state;
    at_details_1_to_3(no_polygon_joins_two_vertices_at_one_rest_position_at);
}

static void eye_slits_are_open_between_the_lid_margins_at(const fm_mesh *mesh, const float *p,
                                                          uint32_t detail)
{
    (void)detail;
    /* The two margins are the eye row's vertices twice over: an upper copy (eyelid_upper) and
     * a lower one (eyelid_lower) at the same x. They must not share a polygon, and the upper
     * copy lies above the lower one. */
    for (int side = 0; side < 2; side++) {
        uint32_t gu = fm_test_group(mesh, side ? "eyelid_upper_r" : "eyelid_upper_l");
        uint32_t gl = fm_test_group(mesh, side ? "eyelid_lower_r" : "eyelid_lower_l");
        uint32_t up_mid =
            fm_test_landmark(mesh, side ? "eyelid_upper_mid_r" : "eyelid_upper_mid_l");
        uint32_t low_mid =
            fm_test_landmark(mesh, side ? "eyelid_lower_mid_r" : "eyelid_lower_mid_l");
        assert_true(member(mesh, gu, up_mid));
        assert_false(member(mesh, gl, up_mid));
        assert_true(member(mesh, gl, low_mid));
        assert_false(member(mesh, gu, low_mid));
        uint32_t upper[MAX_PAIRS], lower[MAX_PAIRS], with_mid = 0;
        uint32_t pairs = fm_test_lid_margins(mesh, p, side, upper, lower, MAX_PAIRS);
        for (uint32_t k = 0; k < pairs; k++) {
            with_mid += upper[k] == up_mid && lower[k] == low_mid;
            assert_true(p[3 * upper[k] + 1] > p[3 * lower[k] + 1]);
            assert_false(share_a_polygon(mesh, upper[k], lower[k]));
        }
        assert_true(pairs >= 3);
        assert_int_equal(with_mid, 1);
    }
}

static void eye_slits_are_open_between_the_lid_margins(void **state)
{
    (void)state;
    at_details_1_to_3(eye_slits_are_open_between_the_lid_margins_at);
}

static void lid_margins_and_eye_corners_are_outside_skin_but_lid_margins_at(const fm_mesh *mesh,
                                                                            const float *p,
                                                                            uint32_t detail)
{
    (void)detail;
    /* Header: "the skin, 0 on both lid margins and the eye corners" (a weight of 0 means no
     * membership). Away from the eyes it is the skin itself, weight 1. */
    uint32_t g = fm_test_group(mesh, "skin_but_lid_margins"), skin = fm_test_group(mesh, "skin");
    fm_vertex_group_desc free_skin = fm_test_group_at(mesh, g);
    for (uint32_t k = 0; k < free_skin.count; k++)
        assert_true(member(mesh, skin, free_skin.vertices[k]));
    for (int side = 0; side < 2; side++) {
        const char *s = side ? "_r" : "_l";
        assert_false(member(mesh, g, sided_landmark(mesh, "eye_inner", s)));
        assert_false(member(mesh, g, sided_landmark(mesh, "eye_outer", s)));
        uint32_t upper[MAX_PAIRS], lower[MAX_PAIRS];
        uint32_t margins = fm_test_lid_margins(mesh, p, side, upper, lower, MAX_PAIRS);
        for (uint32_t k = 0; k < margins; k++) {
            assert_false(member(mesh, g, upper[k]));
            assert_false(member(mesh, g, lower[k]));
        }
        assert_true(margins >= 3);
        const char *far[] = {"mouth_corner", "brow_inner", "brow_outer"};
        for (size_t i = 0; i < COUNT_OF(far); i++)
            assert_float_exact(weight_in(mesh, g, sided_landmark(mesh, far[i], s)), 1.0f);
    }
    const char *centre[] = {"lip_upper_mid", "lip_lower_mid", "nose_tip", "chin", "forehead"};
    for (size_t i = 0; i < COUNT_OF(centre); i++)
        assert_float_exact(weight_in(mesh, g, fm_test_landmark(mesh, centre[i])), 1.0f);
}

static void lid_margins_and_eye_corners_are_outside_skin_but_lid_margins(void **state)
{
    (void)state;
    at_details_1_to_3(lid_margins_and_eye_corners_are_outside_skin_but_lid_margins_at);
}

/* ---- orientation ---------------------------------------------------------------------------- */

static void skin_and_eyeballs_face_the_viewer_at(const fm_mesh *mesh, const float *p,
                                                 uint32_t detail)
{
    /* Front region: |x| < 0.04 m (inside the outer eye corners, x = 0.047) and y > -0.1 m
     * (above the chin's underside, which rightly faces down). A wrongly wound side would turn
     * about half of these normals away, a wrongly wound mesh all; 95% allows a stray vertex
     * where the surface folds (none at the time of writing). */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *nrm = malloc(sizeof(float) * 3 * n);
    assert_non_null(nrm);
    assert_int_equal(fm_mesh_compute_normals(mesh, NULL, 12, nrm, 12), FM_OK);
    fm_vertex_group_desc skin = fm_test_group_at(mesh, fm_test_group(mesh, "skin"));
    uint32_t front = 0, forward = 0;
    for (uint32_t k = 0; k < skin.count; k++) {
        uint32_t v = skin.vertices[k];
        if (fabsf(p[3 * v]) < 0.04f && p[3 * v + 1] > -0.1f) {
            front++;
            forward += nrm[3 * v + 2] > 0.0f;
        }
    }
    if (forward != front)
        print_message("detail %u: %u of %u front skin normals face the viewer\n", (unsigned)detail,
                      (unsigned)forward, (unsigned)front);
    assert_true(front > skin.count / 3);
    assert_true(forward >= 0.95 * front);
    /* The eyeballs are spheres wound outward: every normal points away from the centre (the
     * midpoint of the poles, see eyeballs_are_spheres_behind_the_lid_skin). */
    for (int side = 0; side < 2; side++) {
        fm_vertex_group_desc eye =
            fm_test_group_at(mesh, fm_test_group(mesh, side ? "eyeball_r" : "eyeball_l"));
        double c[3], r;
        eyeball_centre(mesh, p, side, c, &r);
        for (uint32_t k = 0; k < eye.count; k++) {
            const float *q = p + 3 * eye.vertices[k], *m = nrm + 3 * eye.vertices[k];
            assert_true(m[0] * (q[0] - c[0]) + m[1] * (q[1] - c[1]) + m[2] * (q[2] - c[2]) > 0.0);
        }
    }
    free(nrm);
}

static void skin_and_eyeballs_face_the_viewer(void **state)
{
    (void)state;
    at_details_1_to_3(skin_and_eyeballs_face_the_viewer_at);
}

/* ---- texture coordinates -------------------------------------------------------------------- */

/* Per vertex, the UV of its corners; fails the test unless all its corners agree (the skin is a
 * seamless grid, each eye one disc and each other part one patch, so no vertex sits on a seam).
 * Vertices no polygon uses get NAN. */
static float *vertex_uvs(const fm_mesh *mesh)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    float *uv = malloc(sizeof(float) * 2 * n);
    assert_non_null(uv);
    for (uint32_t v = 0; v < 2 * n; v++)
        uv[v] = NAN;
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const uint32_t *idx = info.indices;
    const float *c = info.corner_uvs;
    assert_non_null(c);
    for (uint32_t i = 0; i < info.index_count; i++) {
        uint32_t v = idx[i];
        if (isnan(uv[2 * v])) {
            uv[2 * v] = c[2 * i];
            uv[2 * v + 1] = c[2 * i + 1];
        }
        assert_float_exact(uv[2 * v], c[2 * i]);
        assert_float_exact(uv[2 * v + 1], c[2 * i + 1]);
    }
    return uv;
}

static void uvs_put_the_skin_in_its_rectangle_and_each_eye_in_its_disc_at(const fm_mesh *mesh,
                                                                          const float *p,
                                                                          uint32_t detail)
{
    (void)p;
    (void)detail;
    /* Manual 9.1: the skin grid spans [0, 0.8] x [0, 1]; each eye is a disc of radius 0.09
     * centred at (0.9, 0.85) for the left and (0.9, 0.6) for the right. UVs are floats
     * rounded from doubles: 1e-6 covers that (an ulp of 1 is 1.2e-7). */
    const double tol = 1e-6;
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    assert_non_null(fm_test_mesh_info(mesh).corner_uvs);
    float *uv = vertex_uvs(mesh);
    uint32_t skin = fm_test_group(mesh, "skin"), head = fm_test_group(mesh, "head_back"),
             eyes[2] = {fm_test_group(mesh, "eyeball_l"), fm_test_group(mesh, "eyeball_r")};
    uint32_t sockets[2] = {fm_test_group(mesh, "eye_socket_l"),
                           fm_test_group(mesh, "eye_socket_r")};
    const double cv[2] = {0.85, 0.6};
    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    for (uint32_t v = 0; v < n; v++) {
        assert_false(isnan(uv[2 * v])); /* every vertex is used by a polygon */
        double u = uv[2 * v], w = uv[2 * v + 1];
        int socket = member(mesh, sockets[0], v) || member(mesh, sockets[1], v);
        int eye = member(mesh, eyes[0], v) ? 0 : member(mesh, eyes[1], v) ? 1 : -1;
        if (member(mesh, skin, v) || (member(mesh, head, v) && !socket)) {
            /* the back of the head takes the UVs of the skin's edge it continues */
            assert_true(u >= -tol);
            assert_true(u <= 0.8 + tol);
            assert_true(w >= -tol);
            assert_true(w <= 1.0 + tol);
            if (member(mesh, skin, v)) {
                umin = fmin(umin, u), umax = fmax(umax, u);
                vmin = fmin(vmin, w), vmax = fmax(vmax, w);
            }
        } else if (eye >= 0) {
            assert_true(hypot(u - 0.9, w - cv[eye]) <= 0.09 + tol);
        } else { /* teeth, tongue, cavity and sockets: the strip [0.82, 0.98] x [0, 0.46] */
            assert_true(u >= 0.82 - tol);
            assert_true(u <= 0.98 + tol);
            assert_true(w >= -tol);
            assert_true(w <= 0.46 + tol);
        }
    }
    assert_float_equal(umin, 0.0, tol); /* "spans": both ends are reached */
    assert_float_equal(umax, 0.8, tol);
    assert_float_equal(vmin, 0.0, tol);
    assert_float_equal(vmax, 1.0, tol);
    for (int e = 0; e < 2; e++) { /* the pupil is the disc's centre */
        uint32_t pupil = fm_test_landmark(mesh, e ? "eye_centre_r" : "eye_centre_l");
        assert_float_equal(uv[2 * pupil], 0.9, tol);
        assert_float_equal(uv[2 * pupil + 1], cv[e], tol);
    }
    free(uv);
}

static void uvs_put_the_skin_in_its_rectangle_and_each_eye_in_its_disc(void **state)
{
    (void)state;
    at_details_1_to_3(uvs_put_the_skin_in_its_rectangle_and_each_eye_in_its_disc_at);
}

static void skin_uvs_run_across_and_up_the_face_and_slit_copies_share_them_at(const fm_mesh *mesh,
                                                                              const float *p,
                                                                              uint32_t detail)
{
    (void)detail;
    float *uv = vertex_uvs(mesh);
#define U_OF(name) uv[2 * fm_test_landmark(mesh, name)]
#define V_OF(name) uv[2 * fm_test_landmark(mesh, name) + 1]
    /* u across, from the subject's right (-x) to the left; v up. */
    assert_true(U_OF("mouth_corner_r") < U_OF("lip_upper_mid"));
    assert_true(U_OF("lip_upper_mid") < U_OF("mouth_corner_l"));
    assert_true(U_OF("eye_outer_r") < U_OF("eye_inner_r"));
    assert_true(U_OF("eye_inner_l") < U_OF("eye_outer_l"));
    assert_true(V_OF("chin") < V_OF("lip_lower_mid"));
    assert_true(V_OF("lip_upper_mid") < V_OF("nose_tip"));
    assert_true(V_OF("nose_tip") < V_OF("eye_inner_l"));
    assert_true(V_OF("eye_inner_l") < V_OF("brow_inner_l"));
    assert_true(V_OF("brow_inner_l") < V_OF("forehead"));
#undef U_OF
#undef V_OF
    /* The two copies of a slit vertex share their UV: the lips (coincident at rest) and
     * the lid margins (same x, one in each lid group). */
    uint32_t a[MAX_PAIRS], b[MAX_PAIRS];
    uint32_t lips = coincident_pairs(mesh, p, a, b, MAX_PAIRS);
    for (uint32_t k = 0; k < lips; k++)
        assert_memory_equal(uv + 2 * a[k], uv + 2 * b[k], 2 * sizeof(float));
    assert_true(lips > 0);
    for (int side = 0; side < 2; side++) {
        uint32_t margins = fm_test_lid_margins(mesh, p, side, a, b, MAX_PAIRS);
        for (uint32_t k = 0; k < margins; k++)
            assert_memory_equal(uv + 2 * a[k], uv + 2 * b[k], 2 * sizeof(float));
        assert_true(margins >= 3);
    }
    free(uv);
}

static void skin_uvs_run_across_and_up_the_face_and_slit_copies_share_them(void **state)
{
    (void)state;
    at_details_1_to_3(skin_uvs_run_across_and_up_the_face_and_slit_copies_share_them_at);
}

/* The rest position of a landmark of f's mesh. */
static const float *at(const fm_test_fixture *f, const char *landmark)
{
    return f->rest + 3 * fm_test_landmark(f->mesh, landmark);
}

/* Whether vertex v is in the named group (weight above 0). */
static int in_group(const fm_mesh *mesh, const char *group, uint32_t v)
{
    return member(mesh, fm_test_group(mesh, group), v);
}

static void eyes_sit_behind_the_nose_bridge_and_inside_the_lids_at(fm_test_fixture *f)
{
    for (int side = 0; side < 2; side++) {
        const char *centre = side ? "eye_centre_r" : "eye_centre_l";
        assert_true(at(f, centre)[2] < at(f, "nose_bridge")[2]);
        /* Manual 9.1: the eyeball is the lid surface shrunk by 4.5%, so its front lies closer
         * to the lid's axis (the eyelid rotation's pivot) than the upper lid margin does. */
        fm_muscle_desc d;
        fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
        uint32_t i;
        assert_int_equal(fm_muscles_find(f->layer, side ? "eyelid_upper_r" : "eyelid_upper_l", &i),
                         FM_OK);
        assert_int_equal(fm_muscles_get_muscle(f->layer, i, &d, NULL), FM_OK);
        const float *eye = at(f, centre);
        const float *lid = at(f, side ? "eyelid_upper_mid_r" : "eyelid_upper_mid_l");
        double re = hypot(eye[1] - d.pivot[1], eye[2] - d.pivot[2]);
        double rl = hypot(lid[1] - d.pivot[1], lid[2] - d.pivot[2]);
        assert_true(re < 0.97 * rl);
    }
}

static void eyes_sit_behind_the_nose_bridge_and_inside_the_lids(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              eyes_sit_behind_the_nose_bridge_and_inside_the_lids_at);
}

static void mouth_corners_belong_to_both_lips_at(fm_test_fixture *f)
{
    for (int side = 0; side < 2; side++) {
        uint32_t v = fm_test_landmark(f->mesh, side ? "mouth_corner_r" : "mouth_corner_l");
        assert_true(in_group(f->mesh, "lips_upper", v));
        assert_true(in_group(f->mesh, "lips_lower", v));
        /* Manual 9.1: the lower lip follows the jaw by 1/2 at the corners. */
        assert_float_exact(weight_in(f->mesh, fm_test_group(f->mesh, "jaw"), v), 0.5f);
        /* Undoubled: no other vertex shares the corner's position. */
        for (uint32_t u = 0; u < f->n; u++)
            if (u != v)
                assert_true(memcmp(f->rest + 3 * u, f->rest + 3 * v, 3 * sizeof(float)) != 0);
    }
}

static void mouth_corners_belong_to_both_lips(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              mouth_corners_belong_to_both_lips_at);
}

static void lip_groups_lie_on_their_own_side_of_the_slit_at(fm_test_fixture *f)
{
    /* The two lip groups share only the corners; the upper lip lies at or above the mouth line,
     * the lower at or below it, each within a few millimetres of it. */
    float line = at(f, "lip_upper_mid")[1];
    fm_vertex_group_desc up = fm_test_group_at(f->mesh, fm_test_group(f->mesh, "lips_upper"));
    fm_vertex_group_desc low = fm_test_group_at(f->mesh, fm_test_group(f->mesh, "lips_lower"));
    for (uint32_t k = 0; k < up.count; k++) {
        uint32_t v = up.vertices[k];
        assert_true(f->rest[3 * v + 1] >= line);
        assert_true(f->rest[3 * v + 1] < line + 0.012f);
    }
    uint32_t shared = 0;
    for (uint32_t k = 0; k < low.count; k++) {
        uint32_t v = low.vertices[k];
        assert_true(f->rest[3 * v + 1] <= line);
        assert_true(f->rest[3 * v + 1] > line - 0.012f);
        shared += (uint32_t)in_group(f->mesh, "lips_upper", v);
    }
    assert_int_equal(shared, 2); /* the corners */
}

static void lip_groups_lie_on_their_own_side_of_the_slit(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              lip_groups_lie_on_their_own_side_of_the_slit_at);
}

static void brow_landmarks_lie_in_their_brow_groups_and_corners_in_no_lid_at(fm_test_fixture *f)
{
    static const char *const brow[4][2] = {{"brow_inner_l", "brow_l"},
                                           {"brow_outer_l", "brow_l"},
                                           {"brow_inner_r", "brow_r"},
                                           {"brow_outer_r", "brow_r"}};
    for (int k = 0; k < 4; k++)
        assert_true(in_group(f->mesh, brow[k][1], fm_test_landmark(f->mesh, brow[k][0])));
    static const char *const corners[4] = {"eye_inner_l", "eye_outer_l", "eye_inner_r",
                                           "eye_outer_r"};
    static const char *const lids[4] = {"eyelid_upper_l", "eyelid_lower_l", "eyelid_upper_r",
                                        "eyelid_lower_r"};
    for (int c = 0; c < 4; c++)
        for (int l = 0; l < 4; l++)
            assert_false(in_group(f->mesh, lids[l], fm_test_landmark(f->mesh, corners[c])));
}

static void brow_landmarks_lie_in_their_brow_groups_and_corners_in_no_lid(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              brow_landmarks_lie_in_their_brow_groups_and_corners_in_no_lid_at);
}

/* ---- the parts behind the skin -------------------------------------------------------------- */

/* FNV-1a (64 bits) over little-endian 32-bit words, strings and float bits. */
#define FNV_START 0xcbf29ce484222325ull

static uint64_t fnv_word(uint64_t h, uint32_t w)
{
    for (int i = 0; i < 4; i++) {
        h ^= (w >> (8 * i)) & 0xffu;
        h *= 0x100000001b3ull;
    }
    return h;
}

static uint64_t fnv_float(uint64_t h, float f)
{
    uint32_t w;
    memcpy(&w, &f, sizeof w);
    return fnv_word(h, w);
}

static uint64_t fnv_string(uint64_t h, const char *s)
{
    for (; *s; s++) {
        h ^= (unsigned char)*s;
        h *= 0x100000001b3ull;
    }
    return h;
}

/* The groups and landmarks the face had before the parts behind the skin were added. */
static const char *const SKIN_GROUPS[] = {"skin",
                                          "lips_upper",
                                          "lips_lower",
                                          "jaw",
                                          "maxilla",
                                          "chin",
                                          "nose",
                                          "forehead",
                                          "eyelid_upper_l",
                                          "eyelid_upper_r",
                                          "eyelid_lower_l",
                                          "eyelid_lower_r",
                                          "brow_l",
                                          "brow_r",
                                          "cheek_l",
                                          "cheek_r",
                                          "skin_but_lid_margins"};
static const char *const SKIN_LANDMARKS[] = {"mouth_corner_l",
                                             "mouth_corner_r",
                                             "eye_inner_l",
                                             "eye_inner_r",
                                             "eye_outer_l",
                                             "eye_outer_r",
                                             "eye_centre_l",
                                             "eye_centre_r",
                                             "eyelid_upper_mid_l",
                                             "eyelid_upper_mid_r",
                                             "eyelid_lower_mid_l",
                                             "eyelid_lower_mid_r",
                                             "brow_inner_l",
                                             "brow_inner_r",
                                             "brow_outer_l",
                                             "brow_outer_r",
                                             "lip_upper_mid",
                                             "lip_lower_mid",
                                             "nose_tip",
                                             "nose_bridge",
                                             "chin",
                                             "forehead"};

static void skin_prefix_is_the_face_before_the_parts_bit_for_bit_at(const fm_mesh *mesh,
                                                                    const float *p, uint32_t detail)
{
    /* Fingerprints recorded from the generator before the eyeballs became spheres and the
     * other parts were added: [0] the skin's vertex count, its positions (vertices 0 .. count
     * - 1) and the polygons among them with their corner UVs, [1] the old groups (all but the
     * eyeballs), [2] the old landmarks' positions. The generator promises the same bits on any
     * machine, so these are exact. */
    static const uint64_t pinned[3][3] = {
        {0x750d65b711ee03e2u, 0x5fdf16289bf70ec7u, 0xaf1e523a53c0fe00u},
        {0x265068edffc2fd08u, 0x2c2eff9f93525ebbu, 0xfe7046daf261cbb8u},
        {0xd7e801a415c69e50u, 0x2e109d74a34bc655u, 0x126ab246d63c0684u},
    };
    static const uint32_t skin_counts[3] = {538, 978, 1390};
    fm_mesh_info info = fm_test_mesh_info(mesh);
    fm_vertex_group_desc skin = fm_test_group_at(mesh, fm_test_group(mesh, "skin"));
    assert_int_equal(skin.count, skin_counts[detail - 1]);
    for (uint32_t k = 0; k < skin.count; k++) /* the skin comes first */
        assert_int_equal(skin.vertices[k], k);
    uint32_t n = skin.count;
    uint64_t h = fnv_word(FNV_START, n);
    for (uint32_t i = 0; i < 3 * n; i++)
        h = fnv_float(h, p[i]);
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t a = info.polygon_first[q], b = info.polygon_first[q + 1], inside = 1;
        for (uint32_t i = a; i < b; i++)
            inside &= info.indices[i] < n;
        if (!inside)
            continue;
        h = fnv_word(h, b - a);
        for (uint32_t i = a; i < b; i++) {
            h = fnv_word(h, info.indices[i]);
            h = fnv_float(fnv_float(h, info.corner_uvs[2 * i]), info.corner_uvs[2 * i + 1]);
        }
    }
    assert_true(h == pinned[detail - 1][0]);
    h = FNV_START;
    for (size_t k = 0; k < COUNT_OF(SKIN_GROUPS); k++) {
        fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, SKIN_GROUPS[k]));
        h = fnv_word(fnv_string(h, SKIN_GROUPS[k]), g.count);
        for (uint32_t i = 0; i < g.count; i++)
            h = fnv_float(fnv_word(h, g.vertices[i]), g.weights[i]);
    }
    assert_true(h == pinned[detail - 1][1]);
    h = FNV_START;
    for (size_t k = 0; k < COUNT_OF(SKIN_LANDMARKS); k++) {
        const float *q = p + 3 * fm_test_landmark(mesh, SKIN_LANDMARKS[k]);
        h = fnv_string(h, SKIN_LANDMARKS[k]);
        for (int i = 0; i < 3; i++)
            h = fnv_float(h, q[i]);
    }
    assert_true(h == pinned[detail - 1][2]);
}

static void skin_prefix_is_the_face_before_the_parts_bit_for_bit(void **state)
{
    (void)state;
    at_details_1_to_3(skin_prefix_is_the_face_before_the_parts_bit_for_bit_at);
}

static void parts_follow_the_skin_in_order_each_in_its_group_at(const fm_mesh *mesh, const float *p,
                                                                uint32_t detail)
{
    (void)p;
    (void)detail;
    /* Header: after the skin, eyeball_l, eyeball_r, teeth_upper, teeth_lower, tongue,
     * mouth_cavity, head_back, each a run of vertices of weight 1, in none of the skin's
     * groups; the sockets are part of head_back. */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    uint32_t next = fm_test_group_at(mesh, fm_test_group(mesh, "skin")).count;
    for (size_t k = 0; k < COUNT_OF(PARTS); k++) {
        fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, PARTS[k]));
        assert_true(g.count > 0);
        for (uint32_t i = 0; i < g.count; i++) {
            assert_int_equal(g.vertices[i], next + i);
            assert_float_exact(g.weights[i], 1.0f);
        }
        next += g.count;
    }
    assert_int_equal(next, n);
    uint32_t skin_n = fm_test_group_at(mesh, fm_test_group(mesh, "skin")).count;
    for (size_t k = 0; k < COUNT_OF(SKIN_GROUPS); k++) {
        fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, SKIN_GROUPS[k]));
        for (uint32_t i = 0; i < g.count; i++)
            assert_true(g.vertices[i] < skin_n);
    }
    uint32_t head = fm_test_group(mesh, "head_back");
    for (int side = 0; side < 2; side++) {
        fm_vertex_group_desc g =
            fm_test_group_at(mesh, fm_test_group(mesh, side ? "eye_socket_r" : "eye_socket_l"));
        assert_true(g.count > 0);
        for (uint32_t i = 0; i < g.count; i++) {
            assert_true(member(mesh, head, g.vertices[i]));
            assert_float_exact(g.weights[i], 1.0f);
        }
    }
    /* A polygon lies within one part, but for the back of the head's first ring, which
     * starts on the skin's boundary. */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    unsigned char *vp = vertex_parts(mesh);
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        unsigned char seen = 0;
        for (uint32_t i = info.polygon_first[q]; i < info.polygon_first[q + 1]; i++)
            seen |= (unsigned char)(1u << vp[info.indices[i]]);
        assert_true((seen & (seen - 1)) == 0 || seen == ((1u << P_SKIN) | (1u << P_HEAD)));
    }
    free(vp);
}

static void parts_follow_the_skin_in_order_each_in_its_group(void **state)
{
    (void)state;
    at_details_1_to_3(parts_follow_the_skin_in_order_each_in_its_group_at);
}

static void eyeballs_are_spheres_behind_the_lid_skin_at(const fm_mesh *mesh, const float *p,
                                                        uint32_t detail)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    unsigned char *vp = vertex_parts(mesh);
    double worst = INFINITY, worst_vertex = INFINITY;
    for (int side = 0; side < 2; side++) {
        double c[3], r;
        eyeball_centre(mesh, p, side, c, &r);
        const float *front = p + 3 * fm_test_landmark(mesh, side ? "eye_centre_r" : "eye_centre_l");
        /* The centre lies on the line straight behind the front pole (the landmark), so a
         * rotation about it keeps the pupil on the eye's axis at rest. */
        assert_float_exact((float)c[0], front[0]);
        assert_float_exact((float)c[1], front[1]);
        assert_true(c[2] < front[2]);
        /* About the size of a human eyeball (radius 12 mm). */
        assert_between(r, 0.010, 0.013);
        /* Every vertex at one distance from the centre: floats of about 0.05 m are within
         * 4e-9 m of their value, so 1e-7 m is rounding and nothing more. */
        fm_vertex_group_desc eye =
            fm_test_group_at(mesh, fm_test_group(mesh, side ? "eyeball_r" : "eyeball_l"));
        for (uint32_t k = 0; k < eye.count; k++)
            assert_float_equal(distance3(c, p + 3 * eye.vertices[k]), r, 1e-7);
        /* The skin near the eye lies outside the sphere: its vertices by 3% of the radius, and
         * its polygons (sampled on a 6 x 6 grid per triangle of their fans: what a renderer
         * draws, chords a little inside the lid surface) by 1.5%, the error of two gaze
         * rotations added together. */
        for (uint32_t v = 0; v < info.vertex_count; v++)
            if (vp[v] == P_SKIN && distance3(c, p + 3 * v) < 2.5 * r)
                worst_vertex = fmin(worst_vertex, distance3(c, p + 3 * v) / r - 1.0);
        for (uint32_t q = 0; q < info.polygon_count; q++) {
            uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
            int near = 0;
            for (uint32_t i = 0; i < size; i++)
                near |= vp[info.indices[first + i]] == P_SKIN &&
                        distance3(c, p + 3 * info.indices[first + i]) < 2.5 * r;
            if (!near)
                continue;
            const float *a = p + 3 * info.indices[first];
            for (uint32_t i = 1; i + 1 < size; i++) {
                const float *b = p + 3 * info.indices[first + i];
                const float *e = p + 3 * info.indices[first + i + 1];
                for (int s = 0; s <= 6; s++)
                    for (int t = 0; s + t <= 6; t++) {
                        float x[3];
                        for (int k = 0; k < 3; k++)
                            x[k] =
                                (float)(a[k] + (b[k] - a[k]) * s / 6.0 + (e[k] - a[k]) * t / 6.0);
                        worst = fmin(worst, distance3(c, x) / r - 1.0);
                    }
            }
        }
    }
    print_message("detail %u: the skin near the eyes lies outside the eyeballs by %.1f%% of their "
                  "radius (its vertices by %.1f%%)\n",
                  (unsigned)detail, 100.0 * worst, 100.0 * worst_vertex);
    assert_true(worst_vertex >= 0.03);
    assert_true(worst >= 0.015);
    free(vp);
}

static void eyeballs_are_spheres_behind_the_lid_skin(void **state)
{
    (void)state;
    at_details_1_to_3(eyeballs_are_spheres_behind_the_lid_skin_at);
}

static void eye_openings_show_the_eyeball_or_its_socket_at(const fm_mesh *mesh, const float *p,
                                                           uint32_t detail)
{
    /* Rays from the front (straight, and turned 20 degrees either way about the vertical) over
     * a box about each eye, 0.5 mm apart: one that passes the skin (through the opening)
     * meets the front of the eyeball or of its socket, never the inside of the head; and where
     * the eyeball's silhouette is (within 0.9 radii of its axis, seen straight on) the
     * eyeball. */
    unsigned char *parts = polygon_parts(mesh);
    int all[8] = {1, 1, 1, 1, 1, 1, 1, 1};
    uint32_t socket[2] = {fm_test_group(mesh, "eye_socket_l"), fm_test_group(mesh, "eye_socket_r")};
    fm_mesh_info info = fm_test_mesh_info(mesh);
    uint32_t through = 0, on_socket = 0;
    for (int side = 0; side < 2; side++) {
        double c[3], r;
        eyeball_centre(mesh, p, side, c, &r);
        const float *in = p + 3 * fm_test_landmark(mesh, side ? "eye_inner_r" : "eye_inner_l");
        const float *out = p + 3 * fm_test_landmark(mesh, side ? "eye_outer_r" : "eye_outer_l");
        for (int turn = -1; turn <= 1; turn++) {
            double d[3] = {sin(0.35 * turn), 0.0, -cos(0.35 * turn)};
            /* (offset from round numbers so that no ray runs along an edge of the meshes) */
            for (double x = fmin(in[0], out[0]) + 1.3e-5; x <= fmax(in[0], out[0]); x += 0.0005)
                for (double y = -0.008 + 1.7e-5; y <= 0.010; y += 0.0005) {
                    /* aimed at (x, y) on the plane of the eye corners */
                    double o[3] = {x - 0.1 * d[0], y, in[2] - 0.1 * d[2]};
                    ray_hit h;
                    if (!first_hit(mesh, p, parts, all, o, d, &h) || parts[h.polygon] == P_SKIN)
                        continue;
                    through++;
                    uint32_t v = info.indices[info.polygon_first[h.polygon]];
                    int eye = parts[h.polygon] == (side ? P_EYEBALL_R : P_EYEBALL_L);
                    int sock = member(mesh, socket[side], v);
                    if (!(eye || sock) || !h.front)
                        print_message("detail %u: a ray at (%.4f, %.4f) turned %d meets polygon "
                                      "%u (part %d, front %d)\n",
                                      (unsigned)detail, x, y, turn, (unsigned)h.polygon,
                                      parts[h.polygon], h.front);
                    assert_true(eye || sock);
                    assert_true(h.front);
                    if (turn == 0 && fabs(x - c[0]) < 0.9 * r)
                        assert_true(eye);
                    on_socket += (uint32_t)sock;
                }
        }
    }
    assert_true(through > 100);
    assert_true(on_socket > 0); /* the corners are where the socket shows */
    free(parts);
}

static void eye_openings_show_the_eyeball_or_its_socket(void **state)
{
    (void)state;
    at_details_1_to_3(eye_openings_show_the_eyeball_or_its_socket_at);
}

/* The smallest distance from a vertex of `part` straight forward (+z) to the skin, which it
 * must see from behind (from inside the head); fails the test if some vertex has no skin in
 * front of it, unless `open` (the mouth open: a ray may leave through it). */
static double clearance_in_front(const fm_mesh *mesh, const float *p, const unsigned char *parts,
                                 const unsigned char *vp, int part, int open)
{
    int skin_only[8] = {1, 0, 0, 0, 0, 0, 0, 0};
    const double d[3] = {0.0, 0.0, 1.0};
    double worst = INFINITY;
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    for (uint32_t v = 0; v < n; v++) {
        if (vp[v] != part)
            continue;
        const double o[3] = {p[3 * v], p[3 * v + 1], p[3 * v + 2]};
        ray_hit h;
        int hit = first_hit(mesh, p, parts, skin_only, o, d, &h);
        assert_true(hit || open);
        if (hit) {
            assert_false(h.front);
            worst = fmin(worst, h.t);
        }
    }
    return worst;
}

static void teeth_tongue_and_cavity_lie_behind_the_lips_and_inside_it_at(const fm_mesh *mesh,
                                                                         const float *p,
                                                                         uint32_t detail)
{
    /* At rest the lips are closed: every vertex of the teeth, the tongue and the mouth cavity
     * (its rim included) has the skin in front of it, the teeth by 1.5 mm at least, the rest by
     * 1 mm. */
    unsigned char *parts = polygon_parts(mesh), *vp = vertex_parts(mesh);
    double upper = clearance_in_front(mesh, p, parts, vp, P_TEETH_UPPER, 0);
    double lower = clearance_in_front(mesh, p, parts, vp, P_TEETH_LOWER, 0);
    double tongue = clearance_in_front(mesh, p, parts, vp, P_TONGUE, 0);
    double cavity = clearance_in_front(mesh, p, parts, vp, P_CAVITY, 0);
    print_message("detail %u: skin in front of the upper teeth %.2f mm, lower %.2f mm, tongue "
                  "%.2f mm, cavity %.2f mm\n",
                  (unsigned)detail, 1e3 * upper, 1e3 * lower, 1e3 * tongue, 1e3 * cavity);
    assert_true(upper >= 0.0015);
    assert_true(lower >= 0.0015);
    assert_true(tongue >= 0.001);
    assert_true(cavity >= 0.001);
    /* With the jaw open (the lower teeth, the tongue and the cavity's lower part turning with
     * it, see jaw_opened) the skin still lies in front of them where it is in front at all:
     * seen from behind, 1 mm away at least. */
    for (int step = 1; step <= 2; step++) {
        float *q = jaw_opened(mesh, p, 0.19 * step);
        double open = INFINITY;
        for (int part = P_TEETH_UPPER; part <= P_CAVITY; part++)
            open = fmin(open, clearance_in_front(mesh, q, parts, vp, part, 1));
        print_message("detail %u, jaw %.2f: skin in front of the mouth's parts %.2f mm\n",
                      (unsigned)detail, 0.19 * step, 1e3 * open);
        assert_true(open >= 0.001);
        free(q);
    }
    /* Nothing crosses the cavity's wall, at rest or with the jaw open: a ray from any vertex of
     * the teeth or the tongue up, down or back meets the wall, if at all, on its inner (front)
     * side; the tongue is inside, so its rays all meet it (the front teeth stand forward of the
     * rim, between it and the lips, so rays from them may miss). */
    int cavity_only[8] = {0, 0, 0, 0, 0, 0, 1, 0};
    const double dirs[3][3] = {{0.0, 1.0, 0.0}, {0.0, -1.0, 0.0}, {0.0, 0.0, -1.0}};
    uint32_t n = fm_test_mesh_info(mesh).vertex_count, bad = 0;
    for (int step = 0; step <= 2; step++) {
        float *q = jaw_opened(mesh, p, 0.19 * step);
        for (uint32_t v = 0; v < n; v++) {
            if (vp[v] < P_TEETH_UPPER || vp[v] > P_TONGUE)
                continue;
            for (int k = 0; k < 3; k++) {
                const double o[3] = {q[3 * v], q[3 * v + 1], q[3 * v + 2]};
                ray_hit h;
                int hit = first_hit(mesh, q, parts, cavity_only, o, dirs[k], &h);
                int ok = hit ? h.front : vp[v] != P_TONGUE;
                if (!ok)
                    print_message("detail %u, jaw %.2f: vertex %u (part %d) at (%.4f, %.4f, "
                                  "%.4f) ray %d: hit %d\n",
                                  (unsigned)detail, 0.19 * step, (unsigned)v, vp[v], o[0], o[1],
                                  o[2], k, hit);
                bad += !ok;
            }
        }
        free(q);
    }
    assert_int_equal(bad, 0);
    free(parts);
    free(vp);
}

static void teeth_tongue_and_cavity_lie_behind_the_lips_and_inside_it(void **state)
{
    (void)state;
    at_details_1_to_3(teeth_tongue_and_cavity_lie_behind_the_lips_and_inside_it_at);
}

static void teeth_and_tongue_landmarks_sit_at_the_front_at(const fm_mesh *mesh, const float *p,
                                                           uint32_t detail)
{
    (void)detail;
    const float *up = p + 3 * fm_test_landmark(mesh, "teeth_upper_mid");
    const float *low = p + 3 * fm_test_landmark(mesh, "teeth_lower_mid");
    const float *tip = p + 3 * fm_test_landmark(mesh, "tongue_tip");
    const float *lip = p + 3 * fm_test_landmark(mesh, "lip_upper_mid");
    assert_true(member(mesh, fm_test_group(mesh, "teeth_upper"),
                       fm_test_landmark(mesh, "teeth_upper_mid")));
    assert_true(member(mesh, fm_test_group(mesh, "teeth_lower"),
                       fm_test_landmark(mesh, "teeth_lower_mid")));
    assert_true(member(mesh, fm_test_group(mesh, "tongue"), fm_test_landmark(mesh, "tongue_tip")));
    /* The biting edges: the upper one just below the mouth line (within 5 mm), the lower one
     * behind and below it (a small overbite), each the lowest (highest) point of its row in
     * the middle; the tongue's tip behind the lower incisors and below their edge. */
    assert_between(up[1], lip[1] - 0.005f, lip[1]);
    assert_true(low[1] < up[1]);
    assert_true(low[2] < up[2]);
    assert_true(tip[2] < low[2]);
    assert_true(tip[1] < low[1]);
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    uint32_t gu = fm_test_group(mesh, "teeth_upper"), gl = fm_test_group(mesh, "teeth_lower");
    for (uint32_t v = 0; v < n; v++) {
        if (member(mesh, gu, v))
            assert_true(p[3 * v + 1] >= up[1]);
        if (member(mesh, gl, v))
            assert_true(p[3 * v + 1] <= low[1]);
    }
    /* The tongue lies behind the teeth, inside neither row: a ray from any of its vertices
     * forward, or up, meets a row of teeth (if at all) on its outside, never from within. */
    unsigned char *parts = polygon_parts(mesh), *vp = vertex_parts(mesh);
    int teeth[8] = {0, 0, 0, 1, 1, 0, 0, 0};
    const double dirs[2][3] = {{0.0, 0.0, 1.0}, {0.0, 1.0, 0.0}};
    for (uint32_t v = 0; v < n; v++) {
        if (vp[v] != P_TONGUE)
            continue;
        for (int k = 0; k < 2; k++) {
            const double o[3] = {p[3 * v], p[3 * v + 1], p[3 * v + 2]};
            ray_hit h;
            if (first_hit(mesh, p, parts, teeth, o, dirs[k], &h))
                assert_true(h.front);
        }
    }
    free(parts);
    free(vp);
}

static void teeth_and_tongue_landmarks_sit_at_the_front(void **state)
{
    (void)state;
    at_details_1_to_3(teeth_and_tongue_landmarks_sit_at_the_front_at);
}

static void an_open_mouth_shows_teeth_tongue_and_the_inside_of_the_cavity_at(const fm_mesh *mesh,
                                                                             const float *p,
                                                                             uint32_t detail)
{
    /* The jaw opened by 0.38 rad (the default rig's fully open mouth) and by half that. Rays
     * from the front, straight and turned 30 degrees either way, aimed at points of the mouth
     * opening (the middle 60% of its width, from the upper lip down to the opened lower lip):
     * the first thing they meet is the front of the skin (a lip in the way), a tooth, the
     * tongue, or the front side of the cavity's wall; never the back of the head, the inside
     * of the skin or nothing. (A turned ray aimed low may pass in front of the opened jaw and
     * miss the head: one that meets no part behind the skin is left out, but every straight
     * one must meet them.) */
    unsigned char *parts = polygon_parts(mesh);
    int inside[8] = {1, 1, 1, 1, 1, 1, 1, 1}, behind[8] = {0, 0, 0, 1, 1, 1, 1, 0};
    float mouth = p[3 * fm_test_landmark(mesh, "mouth_corner_l")];
    uint32_t rays = 0, wall = 0;
    for (int step = 1; step <= 2; step++) {
        float *q = jaw_opened(mesh, p, 0.19 * step);
        float top = q[3 * fm_test_landmark(mesh, "lip_upper_mid") + 1];
        float bottom = q[3 * fm_test_landmark(mesh, "lip_lower_mid") + 1];
        float z = q[3 * fm_test_landmark(mesh, "lip_upper_mid") + 2];
        for (int turn = -1; turn <= 1; turn++) {
            double d[3] = {sin(0.52 * turn), 0.0, -cos(0.52 * turn)};
            for (int i = -4; i <= 4; i++)
                for (int j = 1; j < 10; j++) {
                    double x = 0.6 * mouth * i / 4.0, y = top + (bottom - top) * j / 10.0;
                    double o[3] = {x - 0.1 * d[0], y, z - 0.1 * d[2]};
                    ray_hit h;
                    if (turn != 0 && !first_hit(mesh, q, parts, behind, o, d, &h))
                        continue;
                    int hit = first_hit(mesh, q, parts, inside, o, d, &h);
                    int part = hit ? parts[h.polygon] : -1;
                    int ok = part == P_TEETH_UPPER || part == P_TEETH_LOWER || part == P_TONGUE ||
                             ((part == P_CAVITY || part == P_SKIN) && h.front);
                    if (!ok)
                        print_message("detail %u, jaw %.2f: the ray at (%.4f, %.4f) turned %d "
                                      "meets part %d (front %d)\n",
                                      (unsigned)detail, 0.19 * step, x, y, turn, part,
                                      hit ? h.front : -1);
                    assert_true(ok);
                    rays++;
                    wall += (uint32_t)(part == P_CAVITY);
                }
        }
        free(q);
    }
    assert_true(rays > 100);
    assert_true(wall > 0);
    free(parts);
}

static void an_open_mouth_shows_teeth_tongue_and_the_inside_of_the_cavity(void **state)
{
    (void)state;
    at_details_1_to_3(an_open_mouth_shows_teeth_tongue_and_the_inside_of_the_cavity_at);
}

/* An undirected edge of a polygon, smaller vertex first, and whether the polygon runs it
 * forward (from a to b). */
typedef struct edge_use {
    uint32_t a, b;
    int forward;
} edge_use;

static int compare_edges(const void *x, const void *y)
{
    const edge_use *e = x, *f = y;
    if (e->a != f->a)
        return e->a < f->a ? -1 : 1;
    if (e->b != f->b)
        return e->b < f->b ? -1 : 1;
    return e->forward - f->forward;
}

/* The edges of the polygons q with use[parts[q]], sorted; their count in *count. */
static edge_use *polygon_edges(const fm_mesh *mesh, const unsigned char *parts, const int *use,
                               uint32_t *count)
{
    fm_mesh_info info = fm_test_mesh_info(mesh);
    edge_use *e = malloc(sizeof *e * info.index_count);
    assert_non_null(e);
    uint32_t n = 0;
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
        if (!use[parts[q]])
            continue;
        for (uint32_t i = 0; i < size; i++) {
            uint32_t a = info.indices[first + i], b = info.indices[first + (i + 1) % size];
            e[n].a = a < b ? a : b;
            e[n].b = a < b ? b : a;
            e[n].forward = a < b;
            n++;
        }
    }
    qsort(e, n, sizeof *e, compare_edges);
    *count = n;
    return e;
}

static void skin_and_head_back_close_the_head_but_for_the_slits_at(const fm_mesh *mesh,
                                                                   const float *p, uint32_t detail)
{
    (void)p;
    (void)detail;
    /* The skin and the back of the head (the sockets left out) are one surface: every edge is
     * shared by two polygons that run it in opposite directions (one orientation throughout,
     * so the back of the head faces outward as the skin does), except the edges of the mouth
     * and eye slits, which have a single polygon. */
    unsigned char *parts = polygon_parts(mesh);
    int use[8] = {1, 0, 0, 0, 0, 0, 0, 1};
    uint32_t sockets[2] = {fm_test_group(mesh, "eye_socket_l"),
                           fm_test_group(mesh, "eye_socket_r")};
    uint32_t n, single = 0;
    unsigned char *cls = fm_test_lip_classes(mesh);
    const char *lids[4] = {"eyelid_upper_l", "eyelid_upper_r", "eyelid_lower_l", "eyelid_lower_r"};
    uint32_t lid[4];
    for (int k = 0; k < 4; k++)
        lid[k] = fm_test_group(mesh, lids[k]);
    const char *corner_names[4] = {"eye_inner_l", "eye_inner_r", "eye_outer_l", "eye_outer_r"};
    uint32_t corners[4];
    for (int k = 0; k < 4; k++)
        corners[k] = fm_test_landmark(mesh, corner_names[k]);
    /* The polygons kept: the skin's and the back of the head's, but for the sockets' (whose
     * polygons are all their own, so their first corner tells). */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    unsigned char *keep = calloc(info.polygon_count, 1);
    assert_non_null(keep);
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t v = info.indices[info.polygon_first[q]];
        keep[q] = (unsigned char)(use[parts[q]] && !member(mesh, sockets[0], v) &&
                                  !member(mesh, sockets[1], v));
    }
    int keep_use[2] = {0, 1};
    edge_use *e = polygon_edges(mesh, keep, keep_use, &n);
    for (uint32_t i = 0; i < n;) {
        uint32_t j = i;
        while (j < n && e[j].a == e[i].a && e[j].b == e[i].b)
            j++;
        assert_true(j - i <= 2);
        if (j - i == 2) {
            assert_int_not_equal(e[i].forward, e[i + 1].forward);
        } else {
            single++;
            /* a slit edge: both ends on a lip, a lid margin or an eye corner */
            for (int end = 0; end < 2; end++) {
                uint32_t v = end ? e[i].b : e[i].a;
                int on = cls[v] != 0;
                for (int k = 0; k < 4; k++)
                    on |= member(mesh, lid[k], v) || v == corners[k];
                assert_true(on);
            }
        }
        i = j;
    }
    assert_true(single > 0);
    free(keep);
    free(e);
    free(cls);
    free(parts);
}

static void skin_and_head_back_close_the_head_but_for_the_slits(void **state)
{
    (void)state;
    at_details_1_to_3(skin_and_head_back_close_the_head_but_for_the_slits_at);
}

static void closed_parts_are_wound_outward_and_the_cavity_inward_at(const fm_mesh *mesh,
                                                                    const float *p, uint32_t detail)
{
    (void)detail;
    /* The eyeballs, the teeth and the tongue are closed: every edge has two polygons running it
     * opposite ways, and their signed volume (the sum over the fans' triangles of
     * det(a, b, c) / 6 about the part's centroid) is positive, so the winding is outward. The
     * cavity's polygons face into it: toward the centroid of its vertices. The sockets face
     * the viewer. */
    unsigned char *parts = polygon_parts(mesh);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    static const int closed[] = {P_EYEBALL_L, P_EYEBALL_R, P_TEETH_UPPER, P_TEETH_LOWER, P_TONGUE};
    for (size_t k = 0; k < COUNT_OF(closed); k++) {
        int use[8] = {0};
        use[closed[k]] = 1;
        uint32_t n;
        edge_use *e = polygon_edges(mesh, parts, use, &n);
        assert_true(n % 2 == 0);
        for (uint32_t i = 0; i < n; i += 2) {
            assert_int_equal(e[i].a, e[i + 1].a);
            assert_int_equal(e[i].b, e[i + 1].b);
            assert_int_not_equal(e[i].forward, e[i + 1].forward);
            assert_true(i + 2 >= n || e[i + 2].a != e[i].a || e[i + 2].b != e[i].b);
        }
        free(e);
        fm_vertex_group_desc g = fm_test_group_at(mesh, fm_test_group(mesh, PARTS[closed[k] - 1]));
        double c[3] = {0.0, 0.0, 0.0}, volume = 0.0;
        for (uint32_t i = 0; i < g.count; i++)
            for (int a = 0; a < 3; a++)
                c[a] += p[3 * g.vertices[i] + a] / (double)g.count;
        for (uint32_t q = 0; q < info.polygon_count; q++) {
            if (parts[q] != closed[k])
                continue;
            uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
            const float *a = p + 3 * info.indices[first];
            for (uint32_t i = 1; i + 1 < size; i++) {
                const float *b = p + 3 * info.indices[first + i];
                const float *d = p + 3 * info.indices[first + i + 1];
                double x[3] = {a[0] - c[0], a[1] - c[1], a[2] - c[2]};
                double y[3] = {b[0] - c[0], b[1] - c[1], b[2] - c[2]};
                double z[3] = {d[0] - c[0], d[1] - c[1], d[2] - c[2]};
                volume += (x[0] * (y[1] * z[2] - y[2] * z[1]) - x[1] * (y[0] * z[2] - y[2] * z[0]) +
                           x[2] * (y[0] * z[1] - y[1] * z[0])) /
                          6.0;
            }
        }
        assert_true(volume > 1e-8); /* 10 mm^3: even the teeth are larger */
    }
    fm_vertex_group_desc cav = fm_test_group_at(mesh, fm_test_group(mesh, "mouth_cavity"));
    double centre[3] = {0.0, 0.0, 0.0};
    for (uint32_t i = 0; i < cav.count; i++)
        for (int a = 0; a < 3; a++)
            centre[a] += p[3 * cav.vertices[i] + a] / (double)cav.count;
    uint32_t sockets[2] = {fm_test_group(mesh, "eye_socket_l"),
                           fm_test_group(mesh, "eye_socket_r")};
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        double nrm[3], c[3];
        polygon_normal(mesh, p, q, nrm);
        polygon_centroid(mesh, p, q, c);
        if (parts[q] == P_CAVITY)
            assert_true(nrm[0] * (centre[0] - c[0]) + nrm[1] * (centre[1] - c[1]) +
                            nrm[2] * (centre[2] - c[2]) >
                        0.0);
        uint32_t v = info.indices[info.polygon_first[q]];
        if (member(mesh, sockets[0], v) || member(mesh, sockets[1], v))
            assert_true(nrm[2] > 0.0);
    }
    free(parts);
}

static void closed_parts_are_wound_outward_and_the_cavity_inward(void **state)
{
    (void)state;
    at_details_1_to_3(closed_parts_are_wound_outward_and_the_cavity_inward_at);
}

static void jaw_bone_is_the_skin_jaw_and_what_the_jaw_carries_at(const fm_mesh *mesh,
                                                                 const float *p, uint32_t detail)
{
    (void)detail;
    /* Header: jaw_bone is the jaw group's weights on the skin, 1 on the lower teeth and the
     * tongue, nothing on the upper teeth, the eyeballs and the sockets; on the cavity 1 at its
     * lowest vertex, 0 at its highest, with no step between neighbours above 0.5; on the back
     * of the head only under the jaw (below 4 cm above the mouth line, where the skin's own
     * weights reach beside the mouth), fading to 0 with no step above 0.7 (a tear would be a
     * step of 1). */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    uint32_t bone = fm_test_group(mesh, "jaw_bone"), jaw = fm_test_group(mesh, "jaw");
    unsigned char *vp = vertex_parts(mesh);
    uint32_t sockets[2] = {fm_test_group(mesh, "eye_socket_l"),
                           fm_test_group(mesh, "eye_socket_r")};
    float mouth = p[3 * fm_test_landmark(mesh, "lip_upper_mid") + 1];
    uint32_t low = UINT32_MAX, high = UINT32_MAX, fading = 0;
    for (uint32_t v = 0; v < n; v++) {
        float w = weight_in(mesh, bone, v);
        switch (vp[v]) {
        case P_SKIN: assert_float_exact(w, weight_in(mesh, jaw, v)); break;
        case P_TEETH_LOWER:
        case P_TONGUE: assert_float_exact(w, 1.0f); break;
        case P_CAVITY:
            if (low == UINT32_MAX || p[3 * v + 1] < p[3 * low + 1])
                low = v;
            if (high == UINT32_MAX || p[3 * v + 1] > p[3 * high + 1])
                high = v;
            break;
        case P_HEAD:
            if (w > 0.0f) /* the skin's jaw weights reach up beside the mouth to the ear */
                assert_true(p[3 * v + 1] < mouth + 0.04f);
            if (member(mesh, sockets[0], v) || member(mesh, sockets[1], v))
                assert_float_exact(w, 0.0f);
            fading += w > 0.0f && w < 1.0f;
            break;
        default: assert_float_exact(w, 0.0f); break;
        }
    }
    assert_float_exact(weight_in(mesh, bone, low), 1.0f);
    assert_float_exact(weight_in(mesh, bone, high), 0.0f);
    assert_true(fading > 0);
    fm_mesh_info info = fm_test_mesh_info(mesh);
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
        for (uint32_t i = 0; i < size; i++) {
            uint32_t a = info.indices[first + i], b = info.indices[first + (i + 1) % size];
            double step = fabs((double)weight_in(mesh, bone, a) - weight_in(mesh, bone, b));
            if (vp[a] == P_CAVITY && vp[b] == P_CAVITY)
                assert_true(step <= 0.5);
            if (vp[a] == P_HEAD || vp[b] == P_HEAD)
                assert_true(step <= 0.7);
        }
    }
    free(vp);
}

static void jaw_bone_is_the_skin_jaw_and_what_the_jaw_carries(void **state)
{
    (void)state;
    at_details_1_to_3(jaw_bone_is_the_skin_jaw_and_what_the_jaw_carries_at);
}

static void no_polygon_is_duplicate_or_degenerate_at(const fm_mesh *mesh, const float *p,
                                                     uint32_t detail)
{
    (void)detail;
    /* Distinct corners, an area of 0.01 mm^2 at least, and no two polygons on one set of
     * vertices. */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    uint32_t np = info.polygon_count;
    poly_key *keys = malloc(sizeof *keys * np);
    assert_non_null(keys);
    double smallest = INFINITY;
    for (uint32_t q = 0; q < np; q++) {
        uint32_t first = info.polygon_first[q], size = info.polygon_first[q + 1] - first;
        make_key(&keys[q], info.indices + first, size, NULL);
        for (uint32_t i = 1; i < size; i++)
            assert_int_not_equal(keys[q].v[i], keys[q].v[i - 1]);
        double nrm[3];
        polygon_normal(mesh, p, q, nrm);
        smallest = fmin(smallest, 0.5 * sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]));
    }
    assert_true(smallest >= 1e-8);
    qsort(keys, np, sizeof *keys, compare_keys);
    for (uint32_t q = 1; q < np; q++)
        assert_true(compare_keys(&keys[q - 1], &keys[q]) != 0);
    free(keys);
}

static void no_polygon_is_duplicate_or_degenerate(void **state)
{
    (void)state;
    at_details_1_to_3(no_polygon_is_duplicate_or_degenerate_at);
}

static void desc_default_accepts_null(void **state)
{
    (void)state;
    fm_builtin_face_desc_default(NULL); /* documented as a no-op, like every initialiser */
    fm_builtin_face_desc d;
    fm_builtin_face_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.detail, 0);
    assert_null(d.allocator);
}

/* ---- the shape of the back of the head ------------------------------------------------------ */

/* The head_back vertices but for the sockets': 1 per vertex. */
static unsigned char *shell_vertices(const fm_mesh *mesh)
{
    uint32_t n = fm_test_mesh_info(mesh).vertex_count, head = fm_test_group(mesh, "head_back");
    uint32_t sockets[2] = {fm_test_group(mesh, "eye_socket_l"),
                           fm_test_group(mesh, "eye_socket_r")};
    unsigned char *in = calloc(n, 1);
    assert_non_null(in);
    for (uint32_t v = 0; v < n; v++)
        in[v] = (unsigned char)(member(mesh, head, v) && !member(mesh, sockets[0], v) &&
                                !member(mesh, sockets[1], v));
    return in;
}

static void head_back_has_a_human_skull_and_neck_at(const fm_mesh *mesh, const float *p,
                                                    uint32_t detail)
{
    /* Proportions of an adult head for a face of this size (eye distance 64 mm): the skull about
     * 0.15 m wide and 0.19 to 0.20 m deep from the brow; a neck about 0.11 to 0.12 m wide and
     * 0.12 m deep with its front set back 0.05 to 0.06 m behind the chin, its bottom 0.08 to
     * 0.10 m below the chin's lowest point; the back of the skull bulging out over the neck.
     * Measured on the vertices, so the bounds allow a few millimetres for the rings' steps. */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    unsigned char *in = shell_vertices(mesh);
    const float *chin = p + 3 * fm_test_landmark(mesh, "chin");
    const float *brow = p + 3 * fm_test_landmark(mesh, "nose_bridge");
    uint32_t skin = fm_test_group(mesh, "skin");
    double menton = INFINITY; /* the chin's lowest point: the skin's */
    for (uint32_t v = 0; v < n; v++)
        if (member(mesh, skin, v))
            menton = fmin(menton, p[3 * v + 1]);
    double skull_x = 0.0, skull_back = INFINITY, bottom = INFINITY;
    double neck_x = 0.0, neck_front = -INFINITY, neck_back = INFINITY;
    for (uint32_t v = 0; v < n; v++) {
        if (!in[v])
            continue;
        double x = fabs((double)p[3 * v]), y = p[3 * v + 1], z = p[3 * v + 2];
        bottom = fmin(bottom, y);
        if (y > menton + 0.08) { /* the skull: above the jaw */
            skull_x = fmax(skull_x, x);
            skull_back = fmin(skull_back, z);
        }
        if (y < menton - 0.02 && y > menton - 0.06) { /* the neck, below the jaw */
            neck_x = fmax(neck_x, x);
            neck_front = fmax(neck_front, z);
            neck_back = fmin(neck_back, z);
        }
    }
    print_message("detail %u: skull %.3f wide %.3f deep; neck %.3f wide %.3f deep, front %.3f "
                  "behind the chin, bottom %.3f below it\n",
                  (unsigned)detail, 2.0 * skull_x, brow[2] - skull_back, 2.0 * neck_x,
                  neck_front - neck_back, chin[2] - neck_front, menton - bottom);
    assert_between(2.0 * skull_x, 0.14, 0.165);
    assert_between(brow[2] - skull_back, 0.185, 0.215);
    assert_between(2.0 * neck_x, 0.10, 0.125);
    assert_between(neck_front - neck_back, 0.10, 0.13);
    assert_between(chin[2] - neck_front, 0.045, 0.065);
    assert_between(menton - bottom, 0.08, 0.10);
    assert_true(neck_back - skull_back > 0.02);
    assert_true(skull_x - neck_x > 0.015); /* the neck narrower than the skull */
    free(in);
}

static void head_back_has_a_human_skull_and_neck(void **state)
{
    (void)state;
    at_details_1_to_3(head_back_has_a_human_skull_and_neck_at);
}

/* Whether the segment a-b crosses the triangle t0 t1 t2 strictly inside (its ends strictly on
 * either side of the plane, the crossing eps inside every edge), so touching or shared corners
 * do not count. */
static int segment_crosses_triangle(const double *a, const double *b, const double *t0,
                                    const double *t1, const double *t2)
{
    double e1[3], e2[3], nrm[3];
    for (int c = 0; c < 3; c++)
        e1[c] = t1[c] - t0[c], e2[c] = t2[c] - t0[c];
    nrm[0] = e1[1] * e2[2] - e1[2] * e2[1];
    nrm[1] = e1[2] * e2[0] - e1[0] * e2[2];
    nrm[2] = e1[0] * e2[1] - e1[1] * e2[0];
    double len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
    if (len == 0.0)
        return 0;
    const double eps = 1e-7; /* metres: far under any edge, far over float rounding */
    double da = 0.0, db = 0.0;
    for (int c = 0; c < 3; c++)
        da += (a[c] - t0[c]) * nrm[c] / len, db += (b[c] - t0[c]) * nrm[c] / len;
    if (!((da > eps && db < -eps) || (da < -eps && db > eps)))
        return 0;
    double s = da / (da - db), x[3];
    for (int c = 0; c < 3; c++)
        x[c] = a[c] + s * (b[c] - a[c]);
    const double *tri[3] = {t0, t1, t2};
    for (int k = 0; k < 3; k++) { /* x on the inner side of each edge, by more than eps */
        const double *u = tri[k], *w = tri[(k + 1) % 3];
        double ex[3] = {w[0] - u[0], w[1] - u[1], w[2] - u[2]};
        double ux[3] = {x[0] - u[0], x[1] - u[1], x[2] - u[2]};
        double cr[3] = {ex[1] * ux[2] - ex[2] * ux[1], ex[2] * ux[0] - ex[0] * ux[2],
                        ex[0] * ux[1] - ex[1] * ux[0]};
        double el = sqrt(ex[0] * ex[0] + ex[1] * ex[1] + ex[2] * ex[2]);
        if ((cr[0] * nrm[0] + cr[1] * nrm[1] + cr[2] * nrm[2]) / (len * el) <= eps)
            return 0;
    }
    return 1;
}

static void head_back_neither_crosses_itself_nor_the_skin_at(const fm_mesh *mesh, const float *p,
                                                             uint32_t detail)
{
    /* No triangle (polygons fanned from corner 0) of the back of the head crosses another one or
     * a triangle of the skin: an edge of one passing through the other's inside. Triangles with
     * a corner in common are left out (they meet there by construction); so are the sockets,
     * which lie behind the eyes. And every such triangle faces away from a point inside the head
     * (on the mid plane, halfway from the chin to the eyes in height and from the nose tip to
     * the back in depth), as a shell seen from inside without folds does. */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    unsigned char *in = shell_vertices(mesh), *parts = polygon_parts(mesh);
    uint32_t count = 0;
    uint32_t(*tri)[4] = malloc(sizeof *tri * info.index_count);
    assert_non_null(tri);
    for (uint32_t q = 0; q < info.polygon_count; q++) {
        uint32_t f = info.polygon_first[q], e = info.polygon_first[q + 1];
        int head = parts[q] == P_HEAD && in[info.indices[f]];
        if (parts[q] != P_SKIN && !head)
            continue;
        for (uint32_t i = f + 1; i + 1 < e; i++) {
            tri[count][0] = info.indices[f], tri[count][1] = info.indices[i];
            tri[count][2] = info.indices[i + 1], tri[count][3] = (uint32_t)head;
            count++;
        }
    }
    const float *chin = p + 3 * fm_test_landmark(mesh, "chin");
    const float *tip = p + 3 * fm_test_landmark(mesh, "nose_tip");
    const double centre[3] = {0.0, 0.5 * chin[1], 0.5 * (tip[2] + info.bounds_min[2])};
    uint32_t crossings = 0, inward = 0;
    for (uint32_t i = 0; i < count; i++) {
        double a[3][3], lo[3], hi[3];
        for (int k = 0; k < 3; k++)
            for (int c = 0; c < 3; c++)
                a[k][c] = p[3 * tri[i][k] + c];
        for (int c = 0; c < 3; c++)
            lo[c] = fmin(a[0][c], fmin(a[1][c], a[2][c])),
            hi[c] = fmax(a[0][c], fmax(a[1][c], a[2][c]));
        if (tri[i][3]) {
            double e1[3], e2[3], out = 0.0;
            for (int c = 0; c < 3; c++)
                e1[c] = a[1][c] - a[0][c], e2[c] = a[2][c] - a[0][c];
            double nrm[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                             e1[0] * e2[1] - e1[1] * e2[0]};
            for (int c = 0; c < 3; c++)
                out += nrm[c] * ((a[0][c] + a[1][c] + a[2][c]) / 3.0 - centre[c]);
            inward += out <= 0.0;
        }
        for (uint32_t j = i + 1; j < count; j++) {
            if (!tri[i][3] && !tri[j][3])
                continue; /* skin against skin: not this test's business */
            int shared = 0;
            for (int k = 0; k < 3; k++)
                for (int m = 0; m < 3; m++)
                    shared |= tri[i][k] == tri[j][m];
            if (shared)
                continue;
            double b[3][3];
            int apart = 0;
            for (int k = 0; k < 3; k++)
                for (int c = 0; c < 3; c++)
                    b[k][c] = p[3 * tri[j][k] + c];
            for (int c = 0; c < 3; c++)
                apart |= fmax(b[0][c], fmax(b[1][c], b[2][c])) < lo[c] ||
                         fmin(b[0][c], fmin(b[1][c], b[2][c])) > hi[c];
            if (apart)
                continue;
            int cross = 0;
            for (int k = 0; k < 3; k++) {
                cross |= segment_crosses_triangle(a[k], a[(k + 1) % 3], b[0], b[1], b[2]);
                cross |= segment_crosses_triangle(b[k], b[(k + 1) % 3], a[0], a[1], a[2]);
            }
            crossings += (uint32_t)cross;
        }
    }
    if (crossings || inward)
        print_message("detail %u: %u crossings, %u triangles facing inward\n", (unsigned)detail,
                      crossings, inward);
    assert_int_equal(crossings, 0);
    assert_int_equal(inward, 0);
    free(tri);
    free(parts);
    free(in);
}

static void head_back_neither_crosses_itself_nor_the_skin(void **state)
{
    (void)state;
    at_details_1_to_3(head_back_neither_crosses_itself_nor_the_skin_at);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(eyes_sit_behind_the_nose_bridge_and_inside_the_lids),
        cmocka_unit_test(mouth_corners_belong_to_both_lips),
        cmocka_unit_test(lip_groups_lie_on_their_own_side_of_the_slit),
        cmocka_unit_test(brow_landmarks_lie_in_their_brow_groups_and_corners_in_no_lid),
        cmocka_unit_test(desc_default_accepts_null),
        cmocka_unit_test(vertex_counts_grow_with_detail_within_1000_to_4000),
        cmocka_unit_test(detail_0_is_detail_2_bit_for_bit),
        cmocka_unit_test(same_detail_gives_the_same_mesh_twice),
        cmocka_unit_test(detail_above_3_and_bad_descriptors_are_rejected),
        cmocka_unit_test(null_desc_gives_the_default_detail_2_face),
        cmocka_unit_test(a_truncated_desc_takes_defaults_past_its_struct_size),
        cmocka_unit_test(a_larger_desc_is_taken_only_with_a_zero_tail),
        cmocka_unit_test(create_fails_cleanly_when_any_allocation_fails),
        cmocka_unit_test(face_is_human_sized_in_metres),
        cmocka_unit_test(every_vertex_has_a_mirror_image_at_rest),
        cmocka_unit_test(sided_groups_are_mirror_images_and_centre_groups_their_own),
        cmocka_unit_test(polygons_are_mirror_images_with_reversed_winding),
        cmocka_unit_test(required_groups_and_landmarks_exist),
        cmocka_unit_test(skin_and_parts_partition_the_vertices),
        cmocka_unit_test(left_landmarks_are_at_positive_x_and_mirror_the_right_ones),
        cmocka_unit_test(nose_tip_is_the_most_forward_skin_vertex),
        cmocka_unit_test(features_stack_from_mouth_to_nose_eyes_brows_and_forehead),
        cmocka_unit_test(chin_is_the_lowest_landmark),
        cmocka_unit_test(eye_centres_are_on_the_eyeballs),
        cmocka_unit_test(upper_and_lower_lip_are_separate_vertices_at_one_position),
        cmocka_unit_test(no_polygon_joins_two_vertices_at_one_rest_position),
        cmocka_unit_test(eye_slits_are_open_between_the_lid_margins),
        cmocka_unit_test(lid_margins_and_eye_corners_are_outside_skin_but_lid_margins),
        cmocka_unit_test(skin_and_eyeballs_face_the_viewer),
        cmocka_unit_test(uvs_put_the_skin_in_its_rectangle_and_each_eye_in_its_disc),
        cmocka_unit_test(skin_uvs_run_across_and_up_the_face_and_slit_copies_share_them),
        cmocka_unit_test(skin_prefix_is_the_face_before_the_parts_bit_for_bit),
        cmocka_unit_test(parts_follow_the_skin_in_order_each_in_its_group),
        cmocka_unit_test(eyeballs_are_spheres_behind_the_lid_skin),
        cmocka_unit_test(eye_openings_show_the_eyeball_or_its_socket),
        cmocka_unit_test(teeth_tongue_and_cavity_lie_behind_the_lips_and_inside_it),
        cmocka_unit_test(teeth_and_tongue_landmarks_sit_at_the_front),
        cmocka_unit_test(an_open_mouth_shows_teeth_tongue_and_the_inside_of_the_cavity),
        cmocka_unit_test(skin_and_head_back_close_the_head_but_for_the_slits),
        cmocka_unit_test(closed_parts_are_wound_outward_and_the_cavity_inward),
        cmocka_unit_test(head_back_has_a_human_skull_and_neck),
        cmocka_unit_test(head_back_neither_crosses_itself_nor_the_skin),
        cmocka_unit_test(jaw_bone_is_the_skin_jaw_and_what_the_jaw_carries),
        cmocka_unit_test(no_polygon_is_duplicate_or_degenerate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
