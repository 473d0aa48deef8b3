/* Rigs (lib/rig/rig.c, lib/rig/default_rig.c): the default rig's muscles and FACS action units
 * against the manual's tables, look-ups by name and by number and side, every action unit posed
 * on the face (it moves, only on its side, symmetrically, only in its region), fm_rig_create
 * over a caller's layer with each rejected action unit, and the descriptors and info structs of
 * API 0.2 (NULL, truncated and larger struct sizes). */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* A vertex "moves" when it is displaced by more than 0.5 mm, well above float noise (positions
 * ~0.1 m have an ulp of 7.5e-9 m) and small against a face ~0.2 m high. A vertex "stays" when
 * it moves by at most 1 um: 1/500 of that, a few hundred ulps, invisible at any scale. */
#define MOVES 5e-4
#define STAYS 1e-6
/* Mirror tolerance of the issue: 1e-5 of the face's height (about 2 um). */
#define MIRROR_REL 1e-5

static const char *const MUSCLES[] = {
    "zygomatic_major_l",
    "zygomatic_major_r",
    "risorius_l",
    "risorius_r",
    "depressor_anguli_oris_l",
    "depressor_anguli_oris_r",
    "levator_labii_superioris_l",
    "levator_labii_superioris_r",
    "frontalis_inner_l",
    "frontalis_inner_r",
    "frontalis_outer_l",
    "frontalis_outer_r",
    "corrugator_l",
    "corrugator_r",
    "orbicularis_oculi_l",
    "orbicularis_oculi_r",
    "orbicularis_oris",
    "mentalis",
    "buccinator_l",
    "buccinator_r",
    "jaw",
    "eyelid_upper_l",
    "eyelid_upper_r",
    "eye_yaw_l",
    "eye_yaw_r",
    "eye_pitch_l",
    "eye_pitch_r",
    "tongue_raise",
    "tongue_out",
};

static const uint32_t FACS[] = {1,  2,  4,  5,  6,  7,  9,  10, 12, 14, 15, 16, 17, 18,
                                20, 22, 23, 24, 25, 26, 27, 43, 45, 46, 61, 62, 63, 64, 19};
/* Units with no FACS number: the tongue raiser. */
#define UNNUMBERED 1
/* The action units on paired muscles, which come in L and R forms too (manual 9.3). */
static const uint32_t SIDED[] = {1,  2,  4,  5,  6,  7,  9,  10, 12, 14,
                                 15, 16, 20, 43, 45, 46, 61, 62, 63, 64};

/* The manual's table of action units (section 9.3): muscle and activation at value 1. */
typedef struct channel {
    const char *muscle;
    float weight;
} channel;
typedef struct documented_unit {
    const char *name;
    channel channels[6];
} documented_unit;

static const documented_unit DOCUMENTED[] = {
    {"AU1", {{"frontalis_inner_l", 1}, {"frontalis_inner_r", 1}}},
    {"AU2", {{"frontalis_outer_l", 1}, {"frontalis_outer_r", 1}}},
    {"AU4", {{"corrugator_l", 1}, {"corrugator_r", 1}}},
    {"AU5", {{"eyelid_upper_l", -0.35f}, {"eyelid_upper_r", -0.35f}}},
    {"AU6",
     {{"orbicularis_oculi_l", 0.7f},
      {"orbicularis_oculi_r", 0.7f},
      {"zygomatic_major_l", 0.15f},
      {"zygomatic_major_r", 0.15f}}},
    {"AU7",
     {{"orbicularis_oculi_l", 0.5f},
      {"orbicularis_oculi_r", 0.5f},
      {"eyelid_upper_l", 0.25f},
      {"eyelid_upper_r", 0.25f}}},
    {"AU9",
     {{"levator_labii_alaeque_nasi_l", 1},
      {"levator_labii_alaeque_nasi_r", 1},
      {"corrugator_l", 0.2f},
      {"corrugator_r", 0.2f}}},
    {"AU10", {{"levator_labii_superioris_l", 1}, {"levator_labii_superioris_r", 1}}},
    {"AU12", {{"zygomatic_major_l", 1}, {"zygomatic_major_r", 1}}},
    {"AU14", {{"buccinator_l", 1}, {"buccinator_r", 1}}},
    {"AU15", {{"depressor_anguli_oris_l", 1}, {"depressor_anguli_oris_r", 1}}},
    {"AU16", {{"depressor_labii_inferioris_l", 1}, {"depressor_labii_inferioris_r", 1}}},
    {"AU17", {{"mentalis", 1}}},
    {"AU18", {{"orbicularis_oris", 1}}},
    {"AU20", {{"risorius_l", 1}, {"risorius_r", 1}}},
    {"AU22",
     {{"orbicularis_oris", 0.6f},
      {"depressor_labii_inferioris_l", 0.35f},
      {"depressor_labii_inferioris_r", 0.35f},
      {"levator_labii_superioris_l", 0.3f},
      {"levator_labii_superioris_r", 0.3f}}},
    {"AU23", {{"orbicularis_oris", 0.45f}, {"mentalis", 0.2f}}},
    {"AU24", {{"orbicularis_oris", 0.3f}, {"mentalis", 0.5f}}},
    {"AU25",
     {{"depressor_labii_inferioris_l", 0.5f},
      {"depressor_labii_inferioris_r", 0.5f},
      {"levator_labii_superioris_l", 0.25f},
      {"levator_labii_superioris_r", 0.25f}}},
    {"AU26", {{"jaw", 0.5f}}},
    {"AU27", {{"jaw", 1}}},
    {"AU43", {{"eyelid_upper_l", 1}, {"eyelid_upper_r", 1}}},
    {"AU45", {{"eyelid_upper_l", 1}, {"eyelid_upper_r", 1}}},
    {"AU46", {{"eyelid_upper_l", 1}, {"eyelid_upper_r", 1}}},
    {"AU61", {{"eye_yaw_l", 1}, {"eye_yaw_r", 1}}},
    {"AU62", {{"eye_yaw_l", -1}, {"eye_yaw_r", -1}}},
    {"AU63",
     {{"eye_pitch_l", 1},
      {"eye_pitch_r", 1},
      {"eyelid_upper_l", -0.15f},
      {"eyelid_upper_r", -0.15f}}},
    {"AU64",
     {{"eye_pitch_l", -1},
      {"eye_pitch_r", -1},
      {"eyelid_upper_l", 0.3f},
      {"eyelid_upper_r", 0.3f}}},
    {"AU19", {{"tongue_out", 1}}},
    {"tongue_up", {{"tongue_raise", 1}}},
};

/* ---- helpers ------------------------------------------------------------------------------ */


/* An action unit descriptor for fm_rig_get_action_unit to fill (struct_size set). */
static fm_action_unit_desc blank_unit(void)
{
    fm_action_unit_desc d;
    fm_action_unit_desc_default(&d);
    return d;
}

/* Action unit i of the rig (the test fails on an error). */
static fm_action_unit_desc unit_at(const fm_rig *rig, uint32_t i)
{
    fm_action_unit_desc d = blank_unit();
    assert_int_equal(fm_rig_get_action_unit(rig, i, &d), FM_OK);
    return d;
}

/* Muscle m of the layer as built (the test fails on an error). */
static fm_muscle_desc muscle_at(const fm_muscles *layer, uint32_t m)
{
    fm_muscle_desc d;
    fm_muscle_desc_default(&d, FM_MUSCLE_NONE);
    assert_int_equal(fm_muscles_get_muscle(layer, m, &d, NULL), FM_OK);
    return d;
}

static uint32_t unit_count(const fm_rig *rig) { return fm_test_rig_info(rig).action_unit_count; }
static const fm_muscles *layer_of(const fm_rig *rig) { return fm_test_rig_info(rig).muscles; }
static const fm_mesh *mesh_of(const fm_rig *rig) { return fm_test_rig_info(rig).mesh; }

static uint32_t find_unit(const fm_rig *rig, const char *name)
{
    uint32_t i = UINT32_MAX;
    fm_result r = fm_rig_find_action_unit(rig, name, &i);
    if (r != FM_OK)
        print_message("no action unit '%s'\n", name);
    assert_int_equal(r, FM_OK);
    return i;
}

static int ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && strcmp(s + n - k, suffix) == 0;
}

/* Poses one action unit at `value` from rest into f->pos. */
static void pose(fm_test_fixture *f, const char *unit, float value)
{
    fm_face_reset(f->face);
    fm_error err;
    fm_result r = fm_face_set_action_unit(f->face, unit, value, &err);
    if (r != FM_OK)
        print_message("%s\n", err.message);
    assert_int_equal(r, FM_OK);
    assert_int_equal(fm_face_evaluate(f->face, f->pos, 12), FM_OK);
}

static float landmark_y(const fm_test_fixture *f, const char *name)
{
    return f->rest[3 * fm_test_landmark(f->mesh, name) + 1];
}

/* ---- the default rig's contents ------------------------------------------------------------ */

static void default_rig_has_the_named_muscles(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_muscles *layer = layer_of(rig);
    assert_non_null(layer);
    fm_muscles_info info = fm_test_muscles_info(layer);
    assert_int_equal(info.muscle_count, 33); /* manual 9.2 */
    assert_int_equal(fm_test_rig_info(rig).muscle_count, 33);
    for (size_t i = 0; i < COUNT_OF(MUSCLES); i++) {
        uint32_t m;
        if (fm_muscles_find(layer, MUSCLES[i], &m) != FM_OK)
            print_message("no muscle '%s'\n", MUSCLES[i]);
        assert_int_equal(fm_muscles_find(layer, MUSCLES[i], &m), FM_OK);
    }
    assert_int_equal(info.mode, FM_COMBINE_ADDITIVE);
    assert_ptr_equal(info.mesh, mesh_of(rig));
    assert_int_equal(fm_test_rig_info(rig).vertex_count, fm_test_mesh_info(info.mesh).vertex_count);
    fm_rig_destroy(rig);
}

static void paired_muscles_take_their_sides_half_of_the_mask(void **state)
{
    (void)state;
    /* Manual 9.2: a paired muscle moves its side's half of its group (skin_l, ...): the group
     * times a smooth step across the mid-plane, 0.5 on it, so that the two halves add up to the
     * group and a bilateral unit moves a midline vertex as much as its neighbours. The lid
     * rotations keep to their side through their own groups. */
    static const char *const masks[] = {"skin", "maxilla", "jaw", "skin_but_lid_margins"};
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_muscles *layer = layer_of(rig);
    const fm_mesh *mesh = mesh_of(rig);
    uint32_t sided = 0;
    for (uint32_t m = 0; m < fm_test_muscles_info(layer).muscle_count; m++) {
        fm_muscle_desc d = muscle_at(layer, m);
        assert_int_equal(d.side, FM_SIDE_BOTH);
        assert_non_null(d.weight_group); /* "All use a weight group as a mask" */
        if (d.kind != FM_MUSCLE_ROTATION && (ends_with(d.name, "_l") || ends_with(d.name, "_r"))) {
            assert_true(ends_with(d.weight_group, ends_with(d.name, "_l") ? "_l" : "_r"));
            sided++;
        }
    }
    assert_int_equal(sided, 22);
    float *rest = fm_test_positions(mesh);
    double eyes = rest[3 * fm_test_landmark(mesh, "eye_centre_l")] -
                  rest[3 * fm_test_landmark(mesh, "eye_centre_r")];
    for (size_t k = 0; k < COUNT_OF(masks); k++) {
        char l[64], r[64];
        snprintf(l, sizeof l, "%s_l", masks[k]);
        snprintf(r, sizeof r, "%s_r", masks[k]);
        fm_vertex_group_desc whole = fm_test_group_at(mesh, fm_test_group(mesh, masks[k]));
        fm_vertex_group_desc left = fm_test_group_at(mesh, fm_test_group(mesh, l));
        fm_vertex_group_desc right = fm_test_group_at(mesh, fm_test_group(mesh, r));
        uint32_t a = 0, b = 0;
        for (uint32_t i = 0; i < whole.count; i++) {
            uint32_t v = whole.vertices[i];
            double wl = 0.0, wr = 0.0;
            while (a < left.count && left.vertices[a] < v)
                a++;
            while (b < right.count && right.vertices[b] < v)
                b++;
            if (a < left.count && left.vertices[a] == v)
                wl = left.weights[a];
            if (b < right.count && right.vertices[b] == v)
                wr = right.weights[b];
            assert_near(wl + wr, whole.weights[i], 1e-6);
            double x = rest[3 * (size_t)v] / eyes;
            if (x > 0.03)
                assert_near(wl, whole.weights[i], 1e-6);
            if (x < -0.03)
                assert_near(wl, 0.0, 1e-6);
            if (x == 0.0)
                assert_near(wl, 0.5 * whole.weights[i], 1e-6);
        }
    }
    free(rest);
    fm_rig_destroy(rig);
}

static void default_rig_mesh_is_the_builtin_face_of_its_detail(void **state)
{
    (void)state;
    for (uint32_t detail = 0; detail <= 3; detail++) {
        fm_rig *rig = fm_test_default_rig(detail, FM_COMBINE_ADDITIVE);
        fm_mesh *face = fm_test_builtin_face(detail);
        const fm_mesh *mesh = mesh_of(rig);
        fm_mesh_info got = fm_test_mesh_info(mesh), want = fm_test_mesh_info(face);
        uint32_t n = want.vertex_count;
        assert_int_equal(got.vertex_count, n);
        assert_int_equal(got.index_count, want.index_count);
        float *a = fm_test_positions(mesh), *b = fm_test_positions(face);
        assert_memory_equal(a, b, sizeof(float) * 3 * n);
        assert_memory_equal(got.indices, want.indices, sizeof(uint32_t) * want.index_count);
        free(a);
        free(b);
        fm_mesh_destroy(face);
        fm_rig_destroy(rig);
    }
}

static void default_rig_has_every_facs_action_unit_by_name_and_number(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    for (size_t k = 0; k < COUNT_OF(FACS); k++) {
        char name[16];
        snprintf(name, sizeof name, "AU%u", (unsigned)FACS[k]);
        uint32_t by_name = find_unit(rig, name), by_number = UINT32_MAX;
        assert_int_equal(fm_rig_find_action_unit_number(rig, FACS[k], FM_SIDE_BOTH, &by_number),
                         FM_OK);
        assert_int_equal(by_name, by_number);
        fm_action_unit_desc d = unit_at(rig, by_name);
        assert_string_equal(d.name, name);
        assert_int_equal(d.number, FACS[k]);
        assert_int_equal(d.side, FM_SIDE_BOTH);
        assert_true(d.channel_count >= 1);
        assert_non_null(d.description);
        assert_true(strlen(d.description) > 0);
    }
    fm_rig_destroy(rig);
}

static void sided_action_units_are_found_by_name_and_by_number_and_side(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    for (size_t k = 0; k < COUNT_OF(SIDED); k++)
        for (int32_t side = FM_SIDE_LEFT; side <= FM_SIDE_RIGHT; side++) {
            char name[16];
            snprintf(name, sizeof name, "AU%u%s", (unsigned)SIDED[k],
                     side == FM_SIDE_LEFT ? "L" : "R");
            uint32_t by_name = find_unit(rig, name), by_number = UINT32_MAX;
            assert_int_equal(fm_rig_find_action_unit_number(rig, SIDED[k], side, &by_number),
                             FM_OK);
            assert_int_equal(by_name, by_number);
            fm_action_unit_desc d = unit_at(rig, by_name);
            assert_int_equal(d.number, SIDED[k]);
            assert_int_equal(d.side, side);
        }
    /* The issue's example, spelt out. */
    uint32_t l = find_unit(rig, "AU12L"), r = find_unit(rig, "AU12R"), i;
    assert_int_equal(fm_rig_find_action_unit_number(rig, 12, FM_SIDE_LEFT, &i), FM_OK);
    assert_int_equal(i, l);
    assert_int_equal(fm_rig_find_action_unit_number(rig, 12, FM_SIDE_RIGHT, &i), FM_OK);
    assert_int_equal(i, r);
    assert_int_not_equal(l, r);
    fm_rig_destroy(rig);
}

static void every_action_unit_is_found_at_its_own_index(void **state)
{
    (void)state;
    /* Names are unique and say number and side: AU<n>, AU<n>L, AU<n>R; the one unit FACS
     * does not number is tongue_up. */
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    uint32_t count = unit_count(rig);
    assert_int_equal(count, COUNT_OF(FACS) + 2 * COUNT_OF(SIDED) + UNNUMBERED);
    for (uint32_t i = 0; i < count; i++) {
        fm_action_unit_desc d = unit_at(rig, i);
        assert_int_equal(find_unit(rig, d.name), i);
        if (d.number == 0) {
            assert_string_equal(d.name, "tongue_up");
            continue;
        }
        uint32_t j = UINT32_MAX;
        assert_int_equal(fm_rig_find_action_unit_number(rig, d.number, d.side, &j), FM_OK);
        assert_int_equal(j, i);
        char expected[16];
        snprintf(expected, sizeof expected, "AU%u%s", (unsigned)d.number,
                 d.side == FM_SIDE_LEFT    ? "L"
                 : d.side == FM_SIDE_RIGHT ? "R"
                                           : "");
        assert_string_equal(d.name, expected);
    }
    fm_action_unit_desc d = blank_unit();
    assert_int_equal(fm_rig_get_action_unit(rig, count, &d), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_rig_get_action_unit(rig, UINT32_MAX, &d), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_rig_get_action_unit(NULL, 0, &d), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_get_action_unit(rig, 0, NULL), FM_ERR_INVALID_ARG);
    fm_rig_destroy(rig);
}

static void unknown_action_units_are_not_found(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    uint32_t i = 12345;
    const char *names[] = {"AU99", "AU", "", "au12", "AU12 ", "AU12X", "AU120", "AU17L", "12"};
    for (size_t k = 0; k < COUNT_OF(names); k++) {
        assert_int_equal(fm_rig_find_action_unit(rig, names[k], &i), FM_ERR_NOT_FOUND);
        assert_int_equal(i, 12345); /* untouched */
    }
    for (int32_t side = FM_SIDE_BOTH; side <= FM_SIDE_RIGHT; side++)
        assert_int_equal(fm_rig_find_action_unit_number(rig, 99, side, &i), FM_ERR_NOT_FOUND);
    /* AU17 is bilateral only. */
    assert_int_equal(fm_rig_find_action_unit_number(rig, 17, FM_SIDE_LEFT, &i), FM_ERR_NOT_FOUND);
    assert_int_equal(i, 12345);
    /* A prefix is not a match: "AU1" is AU1, not AU12. */
    assert_int_equal(unit_at(rig, find_unit(rig, "AU1")).number, 1);
    assert_int_equal(fm_rig_find_action_unit(NULL, "AU1", &i), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_find_action_unit(rig, NULL, &i), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_find_action_unit(rig, "AU1", NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_find_action_unit_number(rig, 0, FM_SIDE_BOTH, &i), FM_ERR_INVALID_ARG);
    /* A side that is no fm_side is a bad argument, not merely absent. */
    assert_int_equal(fm_rig_find_action_unit_number(rig, 12, FM_SIDE_RIGHT + 1, &i),
                     FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_find_action_unit_number(rig, 12, -1, &i), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_find_action_unit_number(NULL, 1, FM_SIDE_BOTH, &i), FM_ERR_INVALID_ARG);
    fm_rig_destroy(rig);
}

/* 1 when the action unit drives `muscle` with exactly `weight`. */
static int drives(const fm_action_unit_desc *d, const char *muscle, float weight)
{
    for (uint32_t c = 0; c < d->channel_count; c++)
        if (strcmp(d->muscles[c], muscle) == 0)
            return d->weights[c] == weight;
    return 0;
}

static void action_units_drive_the_documented_muscles(void **state)
{
    (void)state;
    /* The manual's table (9.3), for the bilateral forms; a sided form drives the bilateral
     * form's muscles of its side only, with the same weights. */
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_muscles *layer = layer_of(rig);
    for (size_t k = 0; k < COUNT_OF(DOCUMENTED); k++) {
        const documented_unit *u = &DOCUMENTED[k];
        uint32_t n = 0;
        while (n < 6 && u->channels[n].muscle)
            n++;
        fm_action_unit_desc d = unit_at(rig, find_unit(rig, u->name));
        if (d.channel_count != n)
            print_message("%s has %u channels, the manual lists %u\n", u->name,
                          (unsigned)d.channel_count, (unsigned)n);
        assert_int_equal(d.channel_count, n);
        for (uint32_t c = 0; c < n; c++) {
            if (!drives(&d, u->channels[c].muscle, u->channels[c].weight))
                print_message("%s: %s %g not as documented\n", u->name, u->channels[c].muscle,
                              (double)u->channels[c].weight);
            assert_true(drives(&d, u->channels[c].muscle, u->channels[c].weight));
        }
        for (uint32_t c = 0; c < d.channel_count; c++) { /* the names are the layer's */
            uint32_t m;
            assert_int_equal(fm_muscles_find(layer, d.muscles[c], &m), FM_OK);
        }
        for (int s = 0; s < 2; s++) {
            char sided[16];
            snprintf(sided, sizeof sided, "%s%s", u->name, s ? "R" : "L");
            uint32_t i;
            if (fm_rig_find_action_unit(rig, sided, &i) != FM_OK)
                continue; /* bilateral only */
            fm_action_unit_desc e = unit_at(rig, i);
            uint32_t expected = 0;
            for (uint32_t c = 0; c < n; c++)
                if (ends_with(u->channels[c].muscle, s ? "_r" : "_l")) {
                    expected++;
                    assert_true(drives(&e, u->channels[c].muscle, u->channels[c].weight));
                }
            assert_true(expected > 0);
            assert_int_equal(e.channel_count, expected);
        }
    }
    fm_rig_destroy(rig);
}

/* ---- every action unit posed on the face --------------------------------------------------- */

static void every_action_unit_moves_the_face_by_over_half_a_millimetre_at(fm_test_fixture *f)
{
    for (uint32_t a = 0; a < unit_count(f->rig); a++) {
        fm_action_unit_desc d = unit_at(f->rig, a);
        pose(f, d.name, 1.0f);
        double most = 0.0;
        for (uint32_t v = 0; v < f->n; v++)
            most = fmax(most, fm_test_moved(f, v));
        if (!(most > MOVES))
            print_message("detail %u: %s moves the face by %.3g m at most\n", (unsigned)f->detail,
                          d.name, most);
        assert_above(most, MOVES);
    }
}

static void every_action_unit_moves_the_face_by_over_half_a_millimetre(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              every_action_unit_moves_the_face_by_over_half_a_millimetre_at);
}

static void sided_action_units_move_no_vertex_of_the_other_half_at(fm_test_fixture *f)
{
    /* AU12L moves no vertex of the right half (rest x < 0), AU12R none of the left. */
    uint32_t checked = 0;
    for (uint32_t a = 0; a < unit_count(f->rig); a++) {
        fm_action_unit_desc d = unit_at(f->rig, a);
        if (d.side == FM_SIDE_BOTH)
            continue;
        checked++;
        pose(f, d.name, 1.0f);
        double wrong = 0.0, own = 0.0;
        for (uint32_t v = 0; v < f->n; v++) {
            float x = f->rest[3 * v];
            int other = d.side == FM_SIDE_LEFT ? x < 0.0f : x > 0.0f;
            if (other)
                wrong = fmax(wrong, fm_test_moved(f, v));
            else
                own = fmax(own, fm_test_moved(f, v));
        }
        if (wrong > STAYS)
            print_message("detail %u: %s moves the other half by %.3g m\n", (unsigned)f->detail,
                          d.name, wrong);
        assert_at_most(wrong, STAYS);
        assert_above(own, MOVES);
    }
    assert_int_equal(checked, 2 * COUNT_OF(SIDED));
}

static void sided_action_units_move_no_vertex_of_the_other_half(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              sided_action_units_move_no_vertex_of_the_other_half_at);
}

static void no_midline_vertex_moves_more_than_its_neighbours_at(fm_test_fixture *f)
{
    /* A bilateral unit drives both sides' muscles; with masks that split the midline evenly, a
     * vertex on it moves like its neighbours, not by both sides' full pulls (which once moved
     * the forehead's midline vertex 9.4 mm under AU1 against 6.3 mm beside it). */
    fm_mesh_info mi = fm_test_mesh_info(f->mesh);
    double worst = 0.0;
    for (uint32_t a = 0; a < unit_count(f->rig); a++) {
        fm_action_unit_desc d = unit_at(f->rig, a);
        /* Sideways gaze turns both eyes one way: AU61 and AU62 are each other's mirror image
         * (test_face_parts.c). */
        if (d.side != FM_SIDE_BOTH || d.number == 61 || d.number == 62)
            continue;
        pose(f, d.name, 1.0f);
        for (uint32_t p = 0; p < mi.polygon_count; p++)
            for (uint32_t k = mi.polygon_first[p]; k < mi.polygon_first[p + 1]; k++) {
                uint32_t v = mi.indices[k];
                if (f->rest[3 * v] != 0.0f || fm_test_moved(f, v) < MOVES)
                    continue;
                double beside = 0.0;
                for (uint32_t j = mi.polygon_first[p]; j < mi.polygon_first[p + 1]; j++)
                    if (f->rest[3 * mi.indices[j]] != 0.0f)
                        beside = fmax(beside, fm_test_moved(f, mi.indices[j]));
                if (beside > MOVES)
                    worst = fmax(worst, fm_test_moved(f, v) / beside);
            }
    }
    print_message("detail %u: a midline vertex moves at most %.2f times its neighbours\n",
                  (unsigned)f->detail, worst);
    assert_below(worst, 1.25);
}

static void no_midline_vertex_moves_more_than_its_neighbours(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              no_midline_vertex_moves_more_than_its_neighbours_at);
}

static void left_and_right_forms_are_mirror_images_at(fm_test_fixture *f)
{
    float *left = malloc(sizeof(float) * 3 * f->n);
    assert_non_null(left);
    for (size_t k = 0; k < COUNT_OF(SIDED); k++) {
        /* AU61L (the left eye turns left) mirrors AU62R: test_face_parts.c */
        if (SIDED[k] == 61 || SIDED[k] == 62)
            continue;
        char l[16], r[16];
        snprintf(l, sizeof l, "AU%uL", (unsigned)SIDED[k]);
        snprintf(r, sizeof r, "AU%uR", (unsigned)SIDED[k]);
        pose(f, l, 0.8f);
        memcpy(left, f->pos, sizeof(float) * 3 * f->n);
        pose(f, r, 0.8f);
        double e = fm_test_mirror_error(left, f->pos, f->mirror, f->n);
        if (!(e < MIRROR_REL * f->height))
            print_message("detail %u: %s and %s differ from mirror images by %.3g m\n",
                          (unsigned)f->detail, l, r, e);
        assert_below(e, MIRROR_REL * f->height);
    }
    free(left);
}

static void left_and_right_forms_are_mirror_images(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              left_and_right_forms_are_mirror_images_at);
}

static void bilateral_action_units_keep_the_face_symmetric_at(fm_test_fixture *f)
{
    for (uint32_t a = 0; a < unit_count(f->rig); a++) {
        fm_action_unit_desc d = unit_at(f->rig, a);
        /* Sideways gaze turns both eyes one way: AU61 and AU62 are each other's mirror image
         * (test_face_parts.c). */
        if (d.side != FM_SIDE_BOTH || d.number == 61 || d.number == 62)
            continue;
        const float values[2] = {0.5f, 1.0f};
        for (int k = 0; k < 2; k++) {
            pose(f, d.name, values[k]);
            double e = fm_test_mirror_error(f->pos, f->pos, f->mirror, f->n);
            if (!(e < MIRROR_REL * f->height))
                print_message("detail %u: %s at %g: mirror error %.3g m\n", (unsigned)f->detail,
                              d.name, (double)values[k], e);
            assert_below(e, MIRROR_REL * f->height);
        }
    }
}

static void bilateral_action_units_keep_the_face_symmetric(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              bilateral_action_units_keep_the_face_symmetric_at);
}

/* Poses every form (bilateral, L, R) of the numbered units at 1 and fails the test, naming the
 * worst unit, if one moves a vertex whose rest y is above `limit` (want_above) or below it
 * (otherwise) by more than STAYS. `where` says which region that is, for the message. */
static void assert_units_leave_region_still(fm_test_fixture *f, const uint32_t *numbers,
                                            size_t count, int want_above, float limit,
                                            const char *where)
{
    double worst = 0.0;
    const char *worst_unit = "";
    for (uint32_t a = 0; a < unit_count(f->rig); a++) {
        fm_action_unit_desc d = unit_at(f->rig, a);
        int listed = 0;
        for (size_t k = 0; k < count; k++)
            listed |= d.number == numbers[k];
        if (!listed)
            continue;
        pose(f, d.name, 1.0f);
        for (uint32_t v = 0; v < f->n; v++) {
            float y = f->rest[3 * v + 1];
            if (want_above ? y > limit : y < limit) {
                double m = fm_test_moved(f, v);
                if (m > worst) {
                    worst = m;
                    worst_unit = d.name;
                }
            }
        }
    }
    if (worst > STAYS)
        print_message("detail %u: %s moves a vertex %s by %.3g m\n", (unsigned)f->detail,
                      worst_unit, where, worst);
    assert_at_most(worst, STAYS);
}

static void brow_action_units_move_nothing_below_the_nose_tip_at(fm_test_fixture *f)
{
    static const uint32_t brow[] = {1, 2, 4};
    assert_units_leave_region_still(f, brow, COUNT_OF(brow), 0, landmark_y(f, "nose_tip"),
                                    "below the nose tip");
}

static void brow_action_units_move_nothing_below_the_nose_tip(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              brow_action_units_move_nothing_below_the_nose_tip_at);
}

static void eye_action_units_move_nothing_below_the_nose_tip_at(fm_test_fixture *f)
{
    /* The lids and the lid tightener (AU6, the cheek raiser, rightly reaches the mouth). */
    static const uint32_t eye[] = {5, 7, 43, 45, 46};
    assert_units_leave_region_still(f, eye, COUNT_OF(eye), 0, landmark_y(f, "nose_tip"),
                                    "below the nose tip");
}

static void eye_action_units_move_nothing_below_the_nose_tip(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              eye_action_units_move_nothing_below_the_nose_tip_at);
}

static void mouth_action_units_move_nothing_above_the_eye_line_at(fm_test_fixture *f)
{
    /* The issue's list (12, 15-18, 20, 22-27) and the other lip units, 10 and 14. */
    static const uint32_t mouth[] = {10, 12, 14, 15, 16, 17, 18, 20, 22, 23, 24, 25, 26, 27};
    assert_units_leave_region_still(f, mouth, COUNT_OF(mouth), 1, 0.0f, "above the eye line");
}

static void mouth_action_units_move_nothing_above_the_eye_line(void **state)
{
    (void)state;
    fm_test_at_details_1_to_3(FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS,
                              mouth_action_units_move_nothing_above_the_eye_line_at);
}

static void jaw_drop_opens_the_mouth_without_moving_the_upper_lip(void **state)
{
    (void)state;
    /* AU26 turns the jaw group: the lower lip's middle follows fully, the upper lip's middle
     * (jaw weight 0) stays. AU27 is the same rotation at twice the angle, so it opens more. */
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    uint32_t up = fm_test_landmark(f.mesh, "lip_upper_mid");
    uint32_t low = fm_test_landmark(f.mesh, "lip_lower_mid");
    pose(&f, "AU26", 1.0f);
    double drop26 = (double)f.rest[3 * low + 1] - f.pos[3 * low + 1];
    assert_at_most(fm_test_moved(&f, up), STAYS);
    assert_above(drop26, 5e-3); /* a jaw drop opens the lips by several millimetres */
    pose(&f, "AU27", 1.0f);
    double drop27 = (double)f.rest[3 * low + 1] - f.pos[3 * low + 1];
    assert_at_most(fm_test_moved(&f, up), STAYS);
    assert_above(drop27, drop26 + 5e-3);
    fm_test_fixture_close(&f);
}

/* ---- fm_rig_create over a caller's layer ----------------------------------------------------- */

typedef struct custom {
    fm_mesh *mesh;
    fm_muscles *layer;
} custom;

static void open_custom(custom *c)
{
    c->mesh = fm_test_grid(8, 0.5f);
    assert_non_null(c->mesh);
    fm_muscle_desc ms[3];
    const char *names[3] = {"lift", "pull", "squeeze"};
    for (int i = 0; i < 3; i++) {
        fm_muscle_desc_default(&ms[i], FM_MUSCLE_LINEAR);
        ms[i].name = names[i];
        ms[i].origin[0] = (float)(i - 1);
        ms[i].target[0] = (float)(i - 1);
        ms[i].target[1] = 1.0f;
        ms[i].radius = 1.5f;
    }
    c->layer = fm_test_layer(c->mesh, ms, 3, FM_COMBINE_ADDITIVE);
}

static void close_custom(custom *c)
{
    fm_muscles_destroy(c->layer);
    fm_mesh_destroy(c->mesh);
}

static fm_result try_rig(const custom *c, const fm_action_unit_desc *units, uint32_t n,
                         fm_error *err)
{
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = c->layer;
    d.action_units = units;
    d.action_unit_count = n;
    fm_rig *rig = (fm_rig *)(uintptr_t)0x1;
    fm_result r = fm_rig_create(&d, &rig, err);
    if (r == FM_OK) {
        assert_non_null(rig);
        fm_rig_destroy(rig);
    } else {
        assert_null(rig);
        assert_int_equal(err->code, r);
    }
    return r;
}

static void custom_rig_returns_its_action_units_as_given(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    char name[16] = "AU12L", description[32] = "lip corner puller (left)";
    char m0[16] = "pull", m1[16] = "lift";
    const char *muscles[2] = {m0, m1};
    float weights[2] = {0.75f, -0.25f};
    fm_action_unit_desc units[2];
    units[0] = fm_test_action_unit(name, muscles, weights, 2);
    units[0].number = 12;
    units[0].side = FM_SIDE_LEFT;
    units[0].description = description;
    const char *one[1] = {"squeeze"};
    const float w1[1] = {1.0f};
    units[1] = fm_test_action_unit("brace", one, w1, 1);
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = c.layer;
    d.action_units = units;
    d.action_unit_count = 2;
    fm_rig *rig = NULL;
    fm_error err;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    assert_string_equal(err.message, "");
    /* Everything was copied: scribbling over the caller's arrays changes nothing. */
    memset(name, 'x', sizeof name - 1);
    memset(description, 'x', sizeof description - 1);
    memset(m0, 'x', sizeof m0 - 1);
    memset(m1, 'x', sizeof m1 - 1);
    weights[0] = weights[1] = 9.0f;
    fm_rig_info info = fm_test_rig_info(rig);
    assert_ptr_equal(info.muscles, c.layer);
    assert_ptr_equal(info.mesh, c.mesh);
    assert_int_equal(info.action_unit_count, 2);
    assert_int_equal(info.muscle_count, 3);
    assert_int_equal(info.vertex_count, fm_test_mesh_info(c.mesh).vertex_count);
    fm_action_unit_desc got = blank_unit();
    assert_int_equal(fm_rig_get_action_unit(rig, 0, &got), FM_OK);
    assert_int_equal(got.struct_size, sizeof got);
    assert_string_equal(got.name, "AU12L");
    assert_int_equal(got.number, 12);
    assert_int_equal(got.side, FM_SIDE_LEFT);
    assert_string_equal(got.description, "lip corner puller (left)");
    assert_int_equal(got.channel_count, 2);
    assert_string_equal(got.muscles[0], "pull");
    assert_string_equal(got.muscles[1], "lift");
    assert_float_exact(got.weights[0], 0.75f);
    assert_float_exact(got.weights[1], -0.25f);
    assert_int_equal(fm_rig_get_action_unit(rig, 1, &got), FM_OK);
    assert_string_equal(got.name, "brace");
    assert_int_equal(got.number, 0);
    assert_int_equal(got.side, FM_SIDE_BOTH);
    assert_int_equal(got.channel_count, 1);
    assert_string_equal(got.muscles[0], "squeeze");
    uint32_t i;
    assert_int_equal(fm_rig_find_action_unit(rig, "brace", &i), FM_OK);
    assert_int_equal(i, 1);
    assert_int_equal(fm_rig_find_action_unit_number(rig, 12, FM_SIDE_LEFT, &i), FM_OK);
    assert_int_equal(i, 0);
    assert_int_equal(fm_rig_find_action_unit_number(rig, 12, FM_SIDE_BOTH, &i), FM_ERR_NOT_FOUND);
    fm_rig_destroy(rig);
    /* A rig with no action units is a valid rig too. */
    fm_error e2;
    assert_int_equal(try_rig(&c, NULL, 0, &e2), FM_OK);
    close_custom(&c);
}

static void custom_rig_rejects_an_unknown_muscle_naming_it(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *muscles[2] = {"lift", "platysma"};
    const float weights[2] = {1.0f, 1.0f};
    fm_action_unit_desc units[1] = {fm_test_action_unit("AU21", muscles, weights, 2)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_NOT_FOUND);
    assert_non_null(strstr(err.message, "platysma"));
    assert_non_null(strstr(err.message, "AU21"));
    close_custom(&c);
}

static void custom_rig_rejects_duplicate_action_unit_names(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *a[1] = {"lift"}, *b[1] = {"pull"};
    const float w[1] = {1.0f};
    fm_action_unit_desc units[3] = {fm_test_action_unit("up", a, w, 1),
                                    fm_test_action_unit("out", b, w, 1),
                                    fm_test_action_unit("up", b, w, 1)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 3, &err), FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "up"));
    assert_int_equal(try_rig(&c, units, 2, &err), FM_OK); /* without the repeat */
    close_custom(&c);
}

static void custom_rig_rejects_a_muscle_listed_twice_in_one_action_unit(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *muscles[3] = {"lift", "pull", "lift"};
    const float weights[3] = {1.0f, 0.5f, 0.25f};
    fm_action_unit_desc units[1] = {fm_test_action_unit("twice", muscles, weights, 3)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "lift"));
    close_custom(&c);
}

/* Fails the test unless the result of an action unit AU1 driving lift at 1 and pull at `pull`
 * is `code`, and (when it is not FM_OK) the message names `named`. */
static void assert_pull_weight_gives(const custom *c, float pull, fm_result code, const char *named)
{
    const char *muscles[2] = {"lift", "pull"};
    const float weights[2] = {1.0f, pull};
    fm_action_unit_desc units[1] = {fm_test_action_unit("AU1", muscles, weights, 2)};
    fm_error err;
    assert_int_equal(try_rig(c, units, 1, &err), code);
    if (code != FM_OK)
        assert_non_null(strstr(err.message, named));
}

static void custom_rig_rejects_a_muscle_listed_twice_in_a_row(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *muscles[2] = {"pull", "pull"};
    const float weights[2] = {1.0f, 0.5f};
    fm_action_unit_desc units[1] = {fm_test_action_unit("twice", muscles, weights, 2)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "pull"));
    close_custom(&c);
}

static void custom_rig_names_both_repeated_action_units_in_order(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *a[1] = {"lift"};
    const float w[1] = {1.0f};
    fm_action_unit_desc units[3] = {fm_test_action_unit("up", a, w, 1),
                                    fm_test_action_unit("out", a, w, 1),
                                    fm_test_action_unit("up", a, w, 1)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 3, &err), FM_ERR_DUPLICATE_NAME);
    assert_non_null(strstr(err.message, "action_units[0] and [2]"));
    close_custom(&c);
}

static void custom_rig_rejects_over_4096_channels_as_too_large(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    enum { N = 4097 };
    static const char *muscles[N];
    static float weights[N];
    for (int i = 0; i < N; i++) {
        muscles[i] = "lift";
        weights[i] = 1.0f;
    }
    fm_action_unit_desc units[1] = {fm_test_action_unit("huge", muscles, weights, N)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_TOO_LARGE);
    /* At the limit the count passes and the repeated name is what fails. */
    units[0].channel_count = N - 1;
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_DUPLICATE_NAME);
    close_custom(&c);
}

static void action_unit_descriptions_give_the_facs_name_and_side(void **state)
{
    (void)state;
    /* The FACS names of the manual's table (9.3); the sided forms add their side. */
    static const struct {
        const char *name, *description;
    } names[] = {
        {"AU1", "inner brow raiser"},
        {"AU2", "outer brow raiser"},
        {"AU4", "brow lowerer"},
        {"AU5", "upper lid raiser"},
        {"AU6", "cheek raiser"},
        {"AU7", "lid tightener"},
        {"AU9", "nose wrinkler"},
        {"AU10", "upper lip raiser"},
        {"AU12", "lip corner puller"},
        {"AU14", "dimpler"},
        {"AU15", "lip corner depressor"},
        {"AU16", "lower lip depressor"},
        {"AU17", "chin raiser"},
        {"AU18", "lip pucker"},
        {"AU20", "lip stretcher"},
        {"AU22", "lip funneler"},
        {"AU23", "lip tightener"},
        {"AU24", "lip pressor"},
        {"AU25", "lips part"},
        {"AU26", "jaw drop"},
        {"AU27", "mouth stretch"},
        {"AU43", "eyes closed"},
        {"AU45", "blink"},
        {"AU46", "wink"},
    };
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    for (size_t k = 0; k < COUNT_OF(names); k++) {
        fm_action_unit_desc d = unit_at(rig, find_unit(rig, names[k].name));
        assert_string_equal(d.description, names[k].description);
        for (int s = 0; s < 2; s++) {
            char sided[16], expected[64];
            snprintf(sided, sizeof sided, "%s%s", names[k].name, s ? "R" : "L");
            uint32_t i;
            if (fm_rig_find_action_unit(rig, sided, &i) != FM_OK)
                continue;
            snprintf(expected, sizeof expected, "%s (%s)", names[k].description,
                     s ? "right" : "left");
            assert_int_equal(fm_rig_get_action_unit(rig, i, &d), FM_OK);
            assert_string_equal(d.description, expected);
        }
    }
    fm_rig_destroy(rig);
}

/* The built descriptor of a muscle of the default rig. */
static fm_muscle_desc built(const fm_rig *rig, const char *name)
{
    uint32_t i;
    assert_int_equal(fm_muscles_find(layer_of(rig), name, &i), FM_OK);
    return muscle_at(layer_of(rig), i);
}

static void muscles_sit_and_pull_where_the_manual_places_them(void **state)
{
    (void)state;
    /* Manual 9.2, as geometry: each left muscle's force point relative to its landmark and the
     * direction it pulls (target - origin for the linear ones). */
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    const fm_mesh *mesh = mesh_of(rig);
    float *rest = fm_test_positions(mesh);
    const float *corner = rest + 3 * fm_test_landmark(mesh, "mouth_corner_l");
    const float *lip = rest + 3 * fm_test_landmark(mesh, "lip_upper_mid");
    const float *brow_in = rest + 3 * fm_test_landmark(mesh, "brow_inner_l");
    const float *brow_out = rest + 3 * fm_test_landmark(mesh, "brow_outer_l");
    const float *chin = rest + 3 * fm_test_landmark(mesh, "chin");
    const float *eye = rest + 3 * fm_test_landmark(mesh, "eye_centre_l");
    fm_muscle_desc d = built(rig, "zygomatic_major_l");
    assert_memory_equal(d.origin, corner, 3 * sizeof(float)); /* at the corner */
    assert_below(d.origin[0], d.target[0]);                   /* out */
    assert_below(d.origin[1], d.target[1]);                   /* and up */
    d = built(rig, "risorius_l");
    assert_below(corner[0], d.origin[0]);   /* beside the corner */
    assert_below(d.origin[0], d.target[0]); /* out */
    d = built(rig, "depressor_anguli_oris_l");
    assert_below(d.origin[1], corner[1]);   /* below */
    assert_below(d.target[1], d.origin[1]); /* down */
    d = built(rig, "levator_labii_superioris_l");
    assert_below(0.0f, d.origin[0]); /* between middle and corner */
    assert_below(d.origin[0], corner[0]);
    assert_below(corner[1], d.origin[1]);   /* above */
    assert_below(d.origin[1], d.target[1]); /* up */
    d = built(rig, "depressor_labii_inferioris_l");
    assert_below(0.0f, d.origin[0]);
    assert_below(d.origin[0], corner[0]);
    assert_below(d.origin[1], corner[1]);   /* below */
    assert_below(d.target[1], d.origin[1]); /* down */
    d = built(rig, "frontalis_inner_l");
    assert_below(brow_in[1], d.origin[1]);  /* above */
    assert_below(d.origin[1], d.target[1]); /* up */
    d = built(rig, "frontalis_outer_l");
    assert_below(brow_out[1], d.origin[1]);
    assert_below(d.origin[1], d.target[1]);
    d = built(rig, "corrugator_l");
    assert_below(d.target[0], d.origin[0]); /* in */
    assert_below(d.target[1], d.origin[1]); /* and down */
    d = built(rig, "orbicularis_oculi_l");
    assert_memory_equal(d.origin, eye, 3 * sizeof(float));
    d = built(rig, "orbicularis_oris");
    assert_memory_equal(d.origin, lip, 3 * sizeof(float));
    assert_below(d.target[2], d.origin[2]); /* its centre behind the lips */
    d = built(rig, "mentalis");
    assert_below(chin[1], d.origin[1]);     /* above the chin */
    assert_below(d.origin[1], d.target[1]); /* up */
    d = built(rig, "jaw");
    assert_below(corner[1], d.pivot[1]);       /* up */
    assert_below(d.pivot[2], chin[2] - 0.05f); /* and back */
    free(rest);
    fm_rig_destroy(rig);
}

static void custom_rig_rejects_a_non_finite_weight(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const float bad[3] = {NAN, INFINITY, -INFINITY};
    for (int k = 0; k < 3; k++)
        assert_pull_weight_gives(&c, bad[k], FM_ERR_NOT_FINITE, "AU1");
    close_custom(&c);
}

static void custom_rig_rejects_a_weight_beyond_1000(void **state)
{
    (void)state;
    /* The header bounds channel weights to +-1000 (so resolved activations stay finite). */
    custom c;
    open_custom(&c);
    const float bad[4] = {1000.001f, -1000.001f, 1e6f, -3.0e38f};
    for (int k = 0; k < 4; k++)
        assert_pull_weight_gives(&c, bad[k], FM_ERR_RANGE, "pull");
    const char *muscles[2] = {"lift", "pull"};
    const float edge[2] = {1000.0f, -1000.0f};
    fm_action_unit_desc units[1] = {fm_test_action_unit("AU1", muscles, edge, 2)};
    fm_error err;
    assert_int_equal(try_rig(&c, units, 1, &err), FM_OK);
    close_custom(&c);
}

static void custom_rig_rejects_an_action_unit_without_channels(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *muscles[1] = {"lift"};
    const float weights[1] = {1.0f};
    fm_action_unit_desc units[1];
    fm_error err;
    units[0] = fm_test_action_unit("empty", muscles, weights, 0);
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "empty"));
    units[0] = fm_test_action_unit("nomuscles", NULL, weights, 1);
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_INVALID_ARG);
    units[0] = fm_test_action_unit("noweights", muscles, NULL, 1);
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_INVALID_ARG);
    const char *null_name[1] = {NULL};
    units[0] = fm_test_action_unit("nullmuscle", null_name, weights, 1);
    assert_int_equal(try_rig(&c, units, 1, &err), FM_ERR_INVALID_ARG);
    close_custom(&c);
}

static void custom_rig_rejects_bad_struct_sizes_names_and_sides(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *muscles[1] = {"lift"};
    const float weights[1] = {1.0f};
    fm_action_unit_desc units[2];
    fm_error err;
    units[0] = fm_test_action_unit("ok", muscles, weights, 1);
    units[1] = fm_test_action_unit("sized", muscles, weights, 1);
    /* Every element of an array carries one struct_size (it is the stride). */
    units[1].struct_size = sizeof units[1] - 8;
    assert_int_equal(try_rig(&c, units, 2, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "action_units[1].struct_size"));
    /* Under 4 bytes, or not a multiple of the pointer size, is no size at all. */
    units[1] = units[0];
    units[0].struct_size = 2;
    assert_int_equal(try_rig(&c, units, 2, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "struct_size"));
    units[0].struct_size = sizeof units[0] - 4;
    assert_int_equal(try_rig(&c, units, 2, &err), FM_ERR_INVALID_ARG);
    units[0] = units[1];
    units[1] = fm_test_action_unit("", muscles, weights, 1);
    assert_int_equal(try_rig(&c, units, 2, &err), FM_ERR_INVALID_ARG);
    units[1] = fm_test_action_unit(NULL, muscles, weights, 1);
    assert_int_equal(try_rig(&c, units, 2, &err), FM_ERR_INVALID_ARG);
    const int32_t sides[2] = {FM_SIDE_RIGHT + 1, -1};
    for (int k = 0; k < 2; k++) {
        units[1] = fm_test_action_unit("sided", muscles, weights, 1);
        units[1].side = sides[k];
        assert_int_equal(try_rig(&c, units, 2, &err), FM_ERR_INVALID_ARG);
    }
    /* The rig descriptor itself. */
    fm_rig_desc d;
    fm_rig *rig = (fm_rig *)(uintptr_t)0x1;
    fm_rig_desc_default(&d);
    d.muscles = c.layer;
    d.struct_size = 0;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "struct_size"));
    fm_rig_desc_default(&d);
    rig = (fm_rig *)(uintptr_t)0x1;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_ERR_INVALID_ARG); /* no muscles */
    assert_null(rig);
    d.muscles = c.layer;
    d.action_unit_count = 1; /* but no array */
    rig = (fm_rig *)(uintptr_t)0x1;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "desc->action_units"));
    d.action_unit_count = 0;
    assert_int_equal(fm_rig_create(&d, NULL, &err), FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "out"));
    close_custom(&c);
}

/* A rig over the descriptor ctx, made with `allocator` (an fm_test_make_fn). */
static fm_result make_rig(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    fm_rig_desc d = *(const fm_rig_desc *)ctx;
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_result r = fm_rig_create(&d, &rig, err);
    *made = rig;
    return r;
}

static void custom_rig_create_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *a[2] = {"lift", "pull"}, *b[1] = {"squeeze"};
    const float w[2] = {1.0f, 0.5f};
    fm_action_unit_desc units[2] = {fm_test_action_unit("one", a, w, 2),
                                    fm_test_action_unit("two", b, w, 1)};
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = c.layer;
    d.action_units = units;
    d.action_unit_count = 2;
    fm_test_alloc ta;
    fm_error err;
    void *made;
    long n = fm_test_fail_each_allocation(&ta, 100, make_rig, &d, &made, &err);
    fm_rig *rig = made;
    assert_true(n > 1);
    assert_int_equal(unit_count(rig), 2);
    fm_rig_destroy(rig);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
    close_custom(&c);
}

/* The default rig, made with `allocator` (an fm_test_make_fn). */
static fm_result make_default_rig(void *ctx, const fm_allocator *allocator, void **made,
                                  fm_error *err)
{
    (void)ctx;
    fm_default_rig_desc d;
    fm_default_rig_desc_default(&d);
    d.allocator = allocator;
    fm_rig *rig = *made;
    fm_result r = fm_rig_create_default(&d, &rig, err);
    *made = rig;
    return r;
}

static void default_rig_create_fails_cleanly_when_allocation_fails(void **state)
{
    (void)state;
    fm_test_alloc ta;
    fm_error err;
    void *made;
    long n = fm_test_fail_each_allocation(&ta, 200, make_default_rig, NULL, &made, &err);
    fm_rig *rig = made;
    /* Every allocation goes through the caller's hooks: the built-in face (its scratch and the
     * mesh), the rig's scratch, the muscle layer (4) and the rig (2) make 9, so success comes
     * at the 10th attempt. A part built with malloc instead would make it come sooner. */
    assert_true(n >= 10);
    assert_int_equal(unit_count(rig), COUNT_OF(FACS) + 2 * COUNT_OF(SIDED) + UNNUMBERED);
    fm_rig_destroy(rig);
    assert_int_equal(ta.live_blocks, 0);
    assert_int_equal(ta.live_bytes, 0);
}

static void default_rig_rejects_bad_descriptors(void **state)
{
    (void)state;
    fm_default_rig_desc d;
    fm_rig *rig;
    fm_error err;
    fm_default_rig_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.mode, FM_COMBINE_ADDITIVE);
    assert_int_equal(d.detail, 0);
    assert_null(d.allocator);
    const uint32_t sizes[] = {0, 3};
    for (size_t k = 0; k < COUNT_OF(sizes); k++) {
        d.struct_size = sizes[k];
        rig = (fm_rig *)(uintptr_t)0x1;
        assert_int_equal(fm_rig_create_default(&d, &rig, &err), FM_ERR_INVALID_ARG);
        assert_null(rig);
        assert_non_null(strstr(err.message, "fm_rig_create_default: desc->struct_size"));
    }
    const int32_t modes[] = {FM_COMBINE_NONE, FM_COMBINE_SEQUENTIAL + 1, -1};
    for (size_t k = 0; k < COUNT_OF(modes); k++) {
        fm_default_rig_desc_default(&d);
        d.mode = modes[k];
        rig = (fm_rig *)(uintptr_t)0x1;
        assert_int_equal(fm_rig_create_default(&d, &rig, &err), FM_ERR_INVALID_ARG);
        assert_null(rig);
        assert_non_null(strstr(err.message, "mode"));
    }
    fm_default_rig_desc_default(&d);
    d.detail = 4;
    rig = (fm_rig *)(uintptr_t)0x1;
    assert_int_equal(fm_rig_create_default(&d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    /* Reported under the default rig's own name. */
    assert_non_null(strstr(err.message, "fm_rig_create_default"));
    assert_non_null(strstr(err.message, "detail"));
    fm_default_rig_desc_default(&d);
    assert_int_equal(fm_rig_create_default(&d, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_create_default(NULL, NULL, NULL), FM_ERR_INVALID_ARG);
    fm_rig_destroy(NULL); /* a no-op */
    fm_rig_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(fm_rig_get_info(NULL, &info), FM_ERR_INVALID_ARG);
}

static void default_muscles_use_the_documented_masks_and_constants(void **state)
{
    (void)state;
    /* Manual 9.2: which vertex group masks each muscle, the sphincters' gains, the jaw's
     * angle, the lids' and displacement muscles' ranges. */
    static const struct {
        const char *muscle, *mask;
    } masks[] = {
        {"zygomatic_major_l", "skin_l"},
        {"risorius_l", "skin_l"},
        {"depressor_anguli_oris_l", "skin_l"},
        {"buccinator_l", "skin_l"},
        {"orbicularis_oris", "skin"},
        {"levator_labii_superioris_l", "maxilla_l"},
        {"levator_labii_alaeque_nasi_l", "maxilla_l"},
        {"depressor_labii_inferioris_l", "jaw_l"},
        {"mentalis", "jaw"},
        {"frontalis_inner_l", "skin_but_lid_margins_l"},
        {"frontalis_outer_l", "skin_but_lid_margins_l"},
        {"corrugator_l", "skin_but_lid_margins_l"},
        {"orbicularis_oculi_l", "skin_but_lid_margins_l"},
        {"jaw", "jaw_bone"},
        {"eyelid_upper_l", "eyelid_upper_l"},
        {"eye_yaw_l", "eyeball_l"},
        {"eye_pitch_r", "eyeball_r"},
        {"tongue_raise", "tongue"},
        {"tongue_out", "tongue"},
    };
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    for (size_t k = 0; k < COUNT_OF(masks); k++) {
        fm_muscle_desc d = built(rig, masks[k].muscle);
        assert_string_equal(d.weight_group, masks[k].mask);
        if (d.kind != FM_MUSCLE_ROTATION) {
            /* The face's muscles have headroom for several units; the tongue's reach their
             * place at 1. */
            int tongue = strncmp(masks[k].muscle, "tongue", 6) == 0;
            assert_float_exact(d.min_activation, 0.0f);
            assert_float_exact(d.max_activation, tongue ? 1.0f : 1.5f);
        }
    }
    fm_muscle_desc d = built(rig, "orbicularis_oculi_l");
    assert_float_exact(d.gain[0], 0.1f);
    assert_float_exact(d.gain[1], 0.3f);
    assert_float_exact(d.gain[2], 0.0f);
    d = built(rig, "orbicularis_oris");
    assert_float_exact(d.gain[0], 0.6f);
    assert_float_exact(d.gain[1], 0.3f);
    assert_float_exact(d.gain[2], -0.5f);
    d = built(rig, "jaw");
    assert_float_exact(d.angle_per_unit, 0.38f);
    assert_float_exact(d.min_activation, 0.0f);
    assert_float_exact(d.max_activation, 1.0f);
    d = built(rig, "eyelid_upper_l");
    assert_float_exact(d.min_activation, -0.5f);
    assert_float_exact(d.max_activation, 1.0f);
    fm_rig_destroy(rig);
}

static void blink_turns_the_upper_lid_above_the_margin_too(void **state)
{
    (void)state;
    /* The lid is skin over the eye, not only its margin: at AU45 the vertex one row above the
     * margin's middle comes down too, by well over a millimetre (it turns by about 60% of the
     * margin's angle at about the lid's radius). */
    fm_test_fixture f;
    fm_test_fixture_open(&f, 0, FM_COMBINE_ADDITIVE, FM_TEST_NO_EXPRESSIONS);
    assert_int_equal(fm_face_set_action_unit(f.face, "AU45", 1.0f, NULL), FM_OK);
    assert_int_equal(fm_face_evaluate(f.face, f.pos, 12), FM_OK);
    for (int side = 0; side < 2; side++) {
        uint32_t mid = fm_test_landmark(f.mesh, side ? "eyelid_upper_mid_r" : "eyelid_upper_mid_l");
        /* The nearest vertex above the margin's middle (the next row up, same column). */
        uint32_t above = UINT32_MAX;
        double best = INFINITY;
        for (uint32_t v = 0; v < f.n; v++) {
            double dx = f.rest[3 * v] - f.rest[3 * mid],
                   dy = f.rest[3 * v + 1] - f.rest[3 * mid + 1];
            if (dy > 0.0 && fabs(dx) < 0.001 && dy < best) {
                best = dy;
                above = v;
            }
        }
        assert_int_not_equal(above, UINT32_MAX);
        assert_above(f.rest[3 * above + 1] - f.pos[3 * above + 1], 0.0015f);
    }
    fm_test_fixture_close(&f);
}

/* ---- API 0.2: NULL, truncated and larger descriptors, small info structs -------------------- */

/* A descriptor of this library followed by a field it does not know, as a program built against
 * a newer header would pass it. */
typedef struct newer_rig_desc {
    fm_rig_desc d;
    uint64_t later;
} newer_rig_desc;
typedef struct newer_default_rig_desc {
    fm_default_rig_desc d;
    uint64_t later;
} newer_default_rig_desc;
typedef struct newer_action_unit_desc {
    fm_action_unit_desc d;
    uint64_t later;
} newer_action_unit_desc;

/* fm_action_unit_desc as an older header might have declared it: without channel_count. */
typedef struct older_action_unit_desc {
    uint32_t struct_size;
    uint32_t number;
    const char *name;
    const char *description;
} older_action_unit_desc;

static void rig_create_with_a_null_desc_names_the_missing_muscle_layer(void **state)
{
    (void)state;
    /* NULL is the default descriptor, which has no muscle layer to build over. */
    fm_rig *rig = (fm_rig *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_rig_create(NULL, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_int_equal(err.code, FM_ERR_INVALID_ARG);
    assert_non_null(strstr(err.message, "fm_rig_create: desc->muscles must not be NULL"));
    assert_non_null(strstr(err.message, "desc is NULL"));
}

static void default_rig_with_a_null_desc_is_the_one_of_the_default_desc(void **state)
{
    (void)state;
    fm_rig *a = NULL, *b = NULL;
    fm_error err;
    assert_int_equal(fm_rig_create_default(NULL, &a, &err), FM_OK);
    assert_int_equal(err.code, FM_OK);
    fm_default_rig_desc d;
    fm_default_rig_desc_default(&d);
    assert_int_equal(fm_rig_create_default(&d, &b, &err), FM_OK);
    fm_rig_info ia = fm_test_rig_info(a), ib = fm_test_rig_info(b);
    assert_int_equal(ia.action_unit_count, ib.action_unit_count);
    assert_int_equal(ia.muscle_count, ib.muscle_count);
    assert_int_equal(ia.vertex_count, ib.vertex_count);
    assert_int_equal(ia.vertex_count, 2682); /* detail 0 is detail 2 */
    assert_int_equal(fm_test_muscles_info(ia.muscles).mode, FM_COMBINE_ADDITIVE);
    float *pa = fm_test_positions(ia.mesh), *pb = fm_test_positions(ib.mesh);
    assert_memory_equal(pa, pb, sizeof(float) * 3 * ia.vertex_count);
    for (uint32_t m = 0; m < ia.muscle_count; m++) {
        fm_muscle_desc ma = muscle_at(ia.muscles, m), mb = muscle_at(ib.muscles, m);
        assert_string_equal(ma.name, mb.name);
        assert_memory_equal(ma.origin, mb.origin, sizeof ma.origin);
        assert_memory_equal(ma.target, mb.target, sizeof ma.target);
    }
    free(pa);
    free(pb);
    fm_rig_destroy(a);
    fm_rig_destroy(b);
}

static void rig_desc_truncated_before_a_field_leaves_it_at_its_default(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *m[1] = {"lift"};
    const float w[1] = {1.0f};
    fm_action_unit_desc units[1] = {fm_test_action_unit("up", m, w, 1)};
    fm_test_alloc ta;
    fm_test_alloc_init(&ta, 0);
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = c.layer;
    d.action_units = units;
    d.action_unit_count = 1;
    d.allocator = &ta.hooks;
    /* Without the allocator field: the rig is allocated with malloc, not through ta. */
    d.struct_size = offsetof(fm_rig_desc, allocator);
    fm_rig *rig = NULL;
    fm_error err;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_OK);
    assert_int_equal(ta.calls, 0);
    assert_int_equal(unit_count(rig), 1);
    fm_rig_destroy(rig);
    /* Without the count: no action units, although the array is set. */
    d.struct_size = offsetof(fm_rig_desc, action_unit_count);
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_OK);
    assert_int_equal(unit_count(rig), 0);
    assert_int_equal(ta.calls, 0);
    fm_rig_destroy(rig);
    /* With every field, the allocator is used. */
    d.struct_size = sizeof d;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_OK);
    assert_true(ta.calls > 0);
    fm_rig_destroy(rig);
    assert_int_equal(ta.live_blocks, 0);
    close_custom(&c);
}

static void default_rig_desc_truncated_before_mode_is_additive(void **state)
{
    (void)state;
    fm_default_rig_desc d;
    fm_default_rig_desc_default(&d);
    d.detail = 1;
    d.mode = 99; /* past struct_size: never read */
    d.struct_size = offsetof(fm_default_rig_desc, mode);
    fm_rig *rig = NULL;
    fm_error err;
    assert_int_equal(fm_rig_create_default(&d, &rig, &err), FM_OK);
    fm_rig_info info = fm_test_rig_info(rig);
    assert_int_equal(info.vertex_count, 1570); /* detail 1, inside struct_size, was read */
    assert_int_equal(fm_test_muscles_info(info.muscles).mode, FM_COMBINE_ADDITIVE);
    fm_rig_destroy(rig);
}

static void larger_rig_descs_are_read_when_their_tail_is_zero_and_rejected_otherwise(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    newer_rig_desc big;
    memset(&big, 0, sizeof big);
    fm_rig_desc_default(&big.d);
    big.d.struct_size = sizeof big;
    big.d.muscles = c.layer;
    fm_rig *rig = NULL;
    fm_error err;
    assert_int_equal(fm_rig_create(&big.d, &rig, &err), FM_OK);
    fm_rig_destroy(rig);
    big.later = 1;
    rig = (fm_rig *)(uintptr_t)0x1;
    assert_int_equal(fm_rig_create(&big.d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "fm_rig_create: desc sets byte"));
    assert_non_null(strstr(err.message, "newer header"));

    newer_default_rig_desc dd;
    memset(&dd, 0, sizeof dd);
    fm_default_rig_desc_default(&dd.d);
    dd.d.struct_size = sizeof dd;
    dd.later = 7;
    rig = (fm_rig *)(uintptr_t)0x1;
    assert_int_equal(fm_rig_create_default(&dd.d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "fm_rig_create_default: desc sets byte"));
    close_custom(&c);
}

static void action_units_of_a_larger_struct_size_are_read_at_their_stride(void **state)
{
    (void)state;
    custom c;
    open_custom(&c);
    const char *a[2] = {"lift", "pull"}, *b[1] = {"squeeze"};
    const float wa[2] = {0.5f, 0.25f}, wb[1] = {0.75f};
    newer_action_unit_desc units[2];
    memset(units, 0, sizeof units);
    units[0].d = fm_test_action_unit("one", a, wa, 2);
    units[1].d = fm_test_action_unit("two", b, wb, 1);
    units[0].d.struct_size = units[1].d.struct_size = sizeof units[0];
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = c.layer;
    d.action_units = &units[0].d;
    d.action_unit_count = 2;
    fm_rig *rig = NULL;
    fm_error err;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_OK);
    assert_int_equal(unit_count(rig), 2);
    fm_action_unit_desc got = unit_at(rig, 1);
    assert_string_equal(got.name, "two");
    assert_int_equal(got.channel_count, 1);
    assert_string_equal(got.muscles[0], "squeeze");
    assert_float_exact(got.weights[0], 0.75f);
    got = unit_at(rig, 0);
    assert_string_equal(got.name, "one");
    assert_int_equal(got.channel_count, 2);
    assert_string_equal(got.muscles[1], "pull");
    fm_rig_destroy(rig);
    /* A set byte in the second element's tail is refused, naming that element. */
    units[1].later = 1;
    rig = (fm_rig *)(uintptr_t)0x1;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "fm_rig_create: desc->action_units[1] sets byte"));
    close_custom(&c);
}

static void action_units_of_a_smaller_struct_size_take_defaults_past_it(void **state)
{
    (void)state;
    /* An element that ends before side and channel_count has 0 channels, which no action unit
     * may have: the check names the unit (its name was read) and the count it saw. The array's
     * stride is the elements' own size, or the second struct_size would not be found. */
    custom c;
    open_custom(&c);
    older_action_unit_desc units[2];
    memset(units, 0, sizeof units);
    for (int k = 0; k < 2; k++) {
        units[k].struct_size = sizeof units[k];
        units[k].name = k ? "second" : "first";
    }
    assert_int_equal(sizeof units[0], offsetof(fm_action_unit_desc, side));
    fm_rig_desc d;
    fm_rig_desc_default(&d);
    d.muscles = c.layer;
    d.action_units = (const fm_action_unit_desc *)(const void *)units;
    d.action_unit_count = 2;
    fm_rig *rig = (fm_rig *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_rig_create(&d, &rig, &err), FM_ERR_INVALID_ARG);
    assert_null(rig);
    assert_non_null(strstr(err.message, "action_units[0] 'first'"));
    assert_non_null(strstr(err.message, "got 0 channels"));
    close_custom(&c);
}

static void rig_info_writes_no_byte_past_its_struct_size(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    fm_rig_info full = fm_test_rig_info(rig);
    fm_rig_info info;
    memset(&info, 0xab, sizeof info);
    info.struct_size = offsetof(fm_rig_info, muscle_count);
    assert_int_equal(fm_rig_get_info(rig, &info), FM_OK);
    assert_int_equal(info.struct_size, offsetof(fm_rig_info, muscle_count)); /* kept */
    assert_int_equal(info.action_unit_count, full.action_unit_count);
    unsigned char untouched[sizeof info];
    memset(untouched, 0xab, sizeof untouched);
    size_t past = offsetof(fm_rig_info, muscle_count);
    assert_memory_equal((unsigned char *)&info + past, untouched, sizeof info - past);
    /* The whole struct: every field. */
    assert_int_equal(full.struct_size, sizeof full);
    assert_int_equal(full.muscle_count, 33);
    assert_int_equal(full.vertex_count, 1570);
    assert_ptr_equal(full.muscles, layer_of(rig));
    assert_ptr_equal(fm_test_muscles_info(full.muscles).mesh, full.mesh);
    info.struct_size = 3;
    assert_int_equal(fm_rig_get_info(rig, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_rig_get_info(rig, NULL), FM_ERR_INVALID_ARG);
    fm_rig_destroy(rig);
}

static void get_action_unit_writes_no_byte_past_its_struct_size(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(1, FM_COMBINE_ADDITIVE);
    uint32_t i = find_unit(rig, "AU12L");
    fm_action_unit_desc d;
    memset(&d, 0xcd, sizeof d);
    const size_t size = offsetof(fm_action_unit_desc, muscles);
    d.struct_size = size;
    assert_int_equal(fm_rig_get_action_unit(rig, i, &d), FM_OK);
    assert_int_equal(d.struct_size, size);
    assert_string_equal(d.name, "AU12L");
    assert_int_equal(d.number, 12);
    assert_int_equal(d.side, FM_SIDE_LEFT);
    unsigned char untouched[sizeof d];
    memset(untouched, 0xcd, sizeof untouched);
    assert_memory_equal((unsigned char *)&d + size, untouched, sizeof d - size);
    d.struct_size = 0;
    assert_int_equal(fm_rig_get_action_unit(rig, i, &d), FM_ERR_INVALID_ARG);
    fm_rig_destroy(rig);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(default_muscles_use_the_documented_masks_and_constants),
        cmocka_unit_test(blink_turns_the_upper_lid_above_the_margin_too),
        cmocka_unit_test(default_rig_has_the_named_muscles),
        cmocka_unit_test(paired_muscles_take_their_sides_half_of_the_mask),
        cmocka_unit_test(default_rig_mesh_is_the_builtin_face_of_its_detail),
        cmocka_unit_test(default_rig_has_every_facs_action_unit_by_name_and_number),
        cmocka_unit_test(sided_action_units_are_found_by_name_and_by_number_and_side),
        cmocka_unit_test(every_action_unit_is_found_at_its_own_index),
        cmocka_unit_test(unknown_action_units_are_not_found),
        cmocka_unit_test(action_units_drive_the_documented_muscles),
        cmocka_unit_test(every_action_unit_moves_the_face_by_over_half_a_millimetre),
        cmocka_unit_test(sided_action_units_move_no_vertex_of_the_other_half),
        cmocka_unit_test(no_midline_vertex_moves_more_than_its_neighbours),
        cmocka_unit_test(left_and_right_forms_are_mirror_images),
        cmocka_unit_test(bilateral_action_units_keep_the_face_symmetric),
        cmocka_unit_test(brow_action_units_move_nothing_below_the_nose_tip),
        cmocka_unit_test(eye_action_units_move_nothing_below_the_nose_tip),
        cmocka_unit_test(mouth_action_units_move_nothing_above_the_eye_line),
        cmocka_unit_test(jaw_drop_opens_the_mouth_without_moving_the_upper_lip),
        cmocka_unit_test(custom_rig_returns_its_action_units_as_given),
        cmocka_unit_test(custom_rig_rejects_an_unknown_muscle_naming_it),
        cmocka_unit_test(custom_rig_rejects_duplicate_action_unit_names),
        cmocka_unit_test(custom_rig_rejects_a_muscle_listed_twice_in_one_action_unit),
        cmocka_unit_test(custom_rig_rejects_a_muscle_listed_twice_in_a_row),
        cmocka_unit_test(custom_rig_names_both_repeated_action_units_in_order),
        cmocka_unit_test(custom_rig_rejects_over_4096_channels_as_too_large),
        cmocka_unit_test(action_unit_descriptions_give_the_facs_name_and_side),
        cmocka_unit_test(muscles_sit_and_pull_where_the_manual_places_them),
        cmocka_unit_test(custom_rig_rejects_a_non_finite_weight),
        cmocka_unit_test(custom_rig_rejects_a_weight_beyond_1000),
        cmocka_unit_test(custom_rig_rejects_an_action_unit_without_channels),
        cmocka_unit_test(custom_rig_rejects_bad_struct_sizes_names_and_sides),
        cmocka_unit_test(custom_rig_create_fails_cleanly_when_allocation_fails),
        cmocka_unit_test(default_rig_create_fails_cleanly_when_allocation_fails),
        cmocka_unit_test(default_rig_rejects_bad_descriptors),
        cmocka_unit_test(rig_create_with_a_null_desc_names_the_missing_muscle_layer),
        cmocka_unit_test(default_rig_with_a_null_desc_is_the_one_of_the_default_desc),
        cmocka_unit_test(rig_desc_truncated_before_a_field_leaves_it_at_its_default),
        cmocka_unit_test(default_rig_desc_truncated_before_mode_is_additive),
        cmocka_unit_test(larger_rig_descs_are_read_when_their_tail_is_zero_and_rejected_otherwise),
        cmocka_unit_test(action_units_of_a_larger_struct_size_are_read_at_their_stride),
        cmocka_unit_test(action_units_of_a_smaller_struct_size_take_defaults_past_it),
        cmocka_unit_test(rig_info_writes_no_byte_past_its_struct_size),
        cmocka_unit_test(get_action_unit_writes_no_byte_past_its_struct_size),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
