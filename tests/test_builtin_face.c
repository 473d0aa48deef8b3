/* The built-in face (lib/mesh/builtin_face.c): sizes, determinism, the descriptor's checks, exact
 * mirror symmetry of positions, groups and polygons, the documented groups and landmarks and
 * where they sit, the slits of the mouth and eyes, and the orientation of the polygons. */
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
    "nose_bridge",
};
#define LANDMARK_COUNT (sizeof LANDMARKS / sizeof LANDMARKS[0])

/* The sided groups and landmarks' base names (each exists as _l and _r). */
static const char *const SIDED_GROUPS[] = {"eyelid_upper", "eyelid_lower", "brow", "cheek",
                                           "eyeball"};
static const char *const CENTRE_GROUPS[] = {"skin", "lips_upper", "lips_lower",
                                            "jaw",  "maxilla",    "chin",
                                            "nose", "forehead",   "skin_but_lid_margins"};
static const char *const SIDED_LANDMARKS[] = {
    "mouth_corner",     "eye_inner",        "eye_outer",  "eye_centre",
    "eyelid_upper_mid", "eyelid_lower_mid", "brow_inner", "brow_outer"};
static const char *const CENTRE_LANDMARKS[] = {"lip_upper_mid", "lip_lower_mid", "nose_tip",
                                               "chin",          "forehead",      "nose_bridge"};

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

/* ---- sizes, determinism, the descriptor ----------------------------------------------------- */

static void vertex_counts_grow_with_detail_within_400_to_1600(void **state)
{
    (void)state;
    /* The header documents 636, 1108 and 1552 vertices for details 1, 2 and 3. */
    const uint32_t documented[3] = {636, 1108, 1552};
    uint32_t previous = 0;
    for (uint32_t detail = 1; detail <= 3; detail++) {
        fm_mesh *mesh = fm_test_builtin_face(detail);
        uint32_t n = fm_test_mesh_info(mesh).vertex_count;
        assert_in_range(n, 400, 1600);
        assert_true(n > previous);
        assert_int_equal(n, documented[detail - 1]);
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
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 1108);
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
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 636);
    fm_mesh_destroy(mesh);
    d.allocator = (const fm_allocator *)(uintptr_t)0x10;
    assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_OK);
    fm_mesh_destroy(mesh);

    /* A struct_size inside detail: only whole fields are read, so detail takes its default. */
    d.struct_size = (uint32_t)offsetof(fm_builtin_face_desc, detail) + 2;
    assert_int_equal(fm_builtin_face_create(&d, &mesh, &err), FM_OK);
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 1108);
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
    assert_int_equal(fm_test_mesh_info(mesh).vertex_count, 1552);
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
    /* An adult face is about 0.2 m from chin to hairline and 0.14 m across. */
    fm_mesh_info info = fm_test_mesh_info(mesh);
    const float *lo = info.bounds_min, *hi = info.bounds_max;
    assert_between(hi[1] - lo[1], 0.15f, 0.30f);
    assert_between(hi[0] - lo[0], 0.10f, 0.20f);
    assert_between(hi[2] - lo[2], 0.03f, 0.20f);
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

static void skin_and_eyeballs_partition_the_vertices_at(const fm_mesh *mesh, const float *p,
                                                        uint32_t detail)
{
    (void)detail;
    (void)p;
    /* "skin (every vertex but the eyeballs)" and "maxilla (1 - jaw on the skin)". Each weight
     * is a float rounded from a double, so jaw + maxilla is 1 within an ulp or two of 1
     * (1.2e-7); 1e-6 allows that and nothing more. */
    uint32_t n = fm_test_mesh_info(mesh).vertex_count;
    uint32_t skin = fm_test_group(mesh, "skin"), el = fm_test_group(mesh, "eyeball_l");
    uint32_t er = fm_test_group(mesh, "eyeball_r"), jaw = fm_test_group(mesh, "jaw");
    uint32_t maxilla = fm_test_group(mesh, "maxilla");
    assert_int_equal(fm_test_group_at(mesh, skin).count + fm_test_group_at(mesh, el).count +
                         fm_test_group_at(mesh, er).count,
                     n);
    for (uint32_t v = 0; v < n; v++) {
        int in = member(mesh, skin, v) + member(mesh, el, v) + member(mesh, er, v);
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

static void skin_and_eyeballs_partition_the_vertices(void **state)
{
    (void)state;
    at_details_1_to_3(skin_and_eyeballs_partition_the_vertices_at);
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
    assert_true(front > n / 3);
    assert_true(forward >= 0.95 * front);
    /* The eyeball caps are small domes looking forward: every normal. */
    for (int side = 0; side < 2; side++) {
        fm_vertex_group_desc eye =
            fm_test_group_at(mesh, fm_test_group(mesh, side ? "eyeball_r" : "eyeball_l"));
        for (uint32_t k = 0; k < eye.count; k++)
            assert_true(nrm[3 * eye.vertices[k] + 2] > 0.0f);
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
 * seamless grid and each eye one disc, so no vertex sits on a seam). Vertices no polygon uses
 * get NAN. */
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
    uint32_t skin = fm_test_group(mesh, "skin"),
             eyes[2] = {fm_test_group(mesh, "eyeball_l"), fm_test_group(mesh, "eyeball_r")};
    const double cv[2] = {0.85, 0.6};
    double umin = INFINITY, umax = -INFINITY, vmin = INFINITY, vmax = -INFINITY;
    for (uint32_t v = 0; v < n; v++) {
        assert_false(isnan(uv[2 * v])); /* every vertex is used by a polygon */
        double u = uv[2 * v], w = uv[2 * v + 1];
        if (member(mesh, skin, v)) {
            assert_true(u >= -tol);
            assert_true(u <= 0.8 + tol);
            assert_true(w >= -tol);
            assert_true(w <= 1.0 + tol);
            umin = fmin(umin, u), umax = fmax(umax, u);
            vmin = fmin(vmin, w), vmax = fmax(vmax, w);
        } else {
            int e = member(mesh, eyes[0], v) ? 0 : 1;
            assert_true(member(mesh, eyes[e], v));
            assert_true(hypot(u - 0.9, w - cv[e]) <= 0.09 + tol);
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

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(eyes_sit_behind_the_nose_bridge_and_inside_the_lids),
        cmocka_unit_test(mouth_corners_belong_to_both_lips),
        cmocka_unit_test(lip_groups_lie_on_their_own_side_of_the_slit),
        cmocka_unit_test(brow_landmarks_lie_in_their_brow_groups_and_corners_in_no_lid),
        cmocka_unit_test(desc_default_accepts_null),
        cmocka_unit_test(vertex_counts_grow_with_detail_within_400_to_1600),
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
        cmocka_unit_test(skin_and_eyeballs_partition_the_vertices),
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
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
