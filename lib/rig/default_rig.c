/* The default rig: the built-in face, its muscles placed from the face's landmarks, and the FACS
 * action units mapped onto them.
 *
 * Every muscle is placed relative to a landmark, with offsets and sizes in percent of the distance
 * between the eye centres, so the whole placement reads from the two tables below, one row per
 * muscle. Paired muscles are given for the subject's left (+x) and mirrored for the right. */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "alloc.h"
#include "error.h"
#include "mesh.h"
#include "muscle.h"
#include "rig.h"

/* ---- muscles ----------------------------------------------------------------------------- */

typedef struct placed_muscle {
    const char *name; /* paired muscles get _l and _r */
    int32_t kind;     /* FM_MUSCLE_LINEAR or FM_MUSCLE_SPHINCTER */
    int paired;
    const char *anchor; /* landmark; a paired muscle's gets _l or _r */
    /* Whole percentages, so that the table reads as one: offset, pull and radius of the eye
     * distance, gain of a gain of 1. */
    int offset[3];    /* force point Po = anchor + offset */
    int pull[3];      /* linear: Pd - Po; sphincter: centre Pd - Po */
    int radius;       /* R */
    int gain[3];      /* sphincter: K per axis */
    const char *mask; /* vertex group the muscle may move */
} placed_muscle;

/* The fields of placed_muscle in order; 2x: paired (1) or one muscle on the midline (0). */
#define LINEAR FM_MUSCLE_LINEAR
#define SPHINCTER FM_MUSCLE_SPHINCTER
/* clang-format off */
static const placed_muscle MUSCLES[] = {
    /* name                        kind       2x anchor           offset          pull             R   gain            mask */
    {"zygomatic_major",            LINEAR,    1, "mouth_corner",  {  0,   0,  0}, { 10,  11,  -3}, 42, {  0,  0,   0}, "skin"},
    {"risorius",                   LINEAR,    1, "mouth_corner",  {  2,   0,  0}, { 12,   0,  -3}, 36, {  0,  0,   0}, "skin"},
    {"depressor_anguli_oris",      LINEAR,    1, "mouth_corner",  {  2,  -5,  0}, {  3, -11,   0}, 36, {  0,  0,   0}, "skin"},
    {"levator_labii_superioris",   LINEAR,    1, "mouth_corner",  {-15,   8,  3}, {  1,  10,   2}, 30, {  0,  0,   0}, "maxilla"},
    {"levator_labii_alaeque_nasi", LINEAR,    1, "eye_inner",     { -5, -55, 10}, {  0,   9,   1}, 30, {  0,  0,   0}, "maxilla"},
    {"depressor_labii_inferioris", LINEAR,    1, "mouth_corner",  {-15,  -6,  0}, {  2,  -9,   1}, 32, {  0,  0,   0}, "jaw"},
    {"buccinator",                 LINEAR,    1, "mouth_corner",  {  5,   0, -5}, {  7,   0,  -6}, 30, {  0,  0,   0}, "skin"},
    {"frontalis_inner",            LINEAR,    1, "brow_inner",    {  0,  15,  0}, {  0,  14,   0}, 55, {  0,  0,   0}, "skin_but_lid_margins"},
    {"frontalis_outer",            LINEAR,    1, "brow_outer",    {  0,  15,  0}, {  0,  14,   0}, 55, {  0,  0,   0}, "skin_but_lid_margins"},
    {"corrugator",                 LINEAR,    1, "brow_inner",    {  2,  -2,  0}, { -9,  -6,   0}, 35, {  0,  0,   0}, "skin_but_lid_margins"},
    {"orbicularis_oculi",          SPHINCTER, 1, "eye_centre",    {  0,   0,  0}, {  0,   0,   0}, 62, { 10, 30,   0}, "skin_but_lid_margins"},
    {"orbicularis_oris",           SPHINCTER, 0, "lip_upper_mid", {  0,   0,  0}, {  0,   0, -25}, 60, { 60, 30, -50}, "skin"},
    {"mentalis",                   LINEAR,    0, "chin",          {  0,   5,  0}, {  0,   8,   3}, 40, {  0,  0,   0}, "jaw"},
};
/* clang-format on */
#undef LINEAR
#undef SPHINCTER

#define MUSCLE_ROWS (sizeof MUSCLES / sizeof MUSCLES[0])

/* A table percentage as a fraction. The division is correctly rounded, so 15 gives exactly the
 * float 0.15f: the placement is the same, bit for bit, as with the fractions written out. */
static float percent(int value) { return (float)value / 100.0f; }

/* The jaw turns about the x axis through a point behind and above the mouth (near the jaw
 * joints), relative to the nose tip; the lids turn about their eye's axis (found from the lid
 * margins, below). */
static const float JAW_PIVOT_OFFSET[3] = {0.0f, 0.23f, -1.56f};
#define JAW_ANGLE 0.38f     /* radians, mouth fully open */
#define ACTIVATION_MAX 1.5f /* headroom for several action units driving one muscle */
#define EYELID_OPEN (-0.5f) /* the lid raiser can lift the lid half a closure past rest */

/* Each table row once or twice (paired), and the three rotations beside the table. */
#define MUSCLE_MAX (2 * MUSCLE_ROWS + 3)
/* Room for any muscle, landmark or group name with its side: the longest,
 * "levator_labii_alaeque_nasi_l", has 28 characters. */
#define NAME_SIZE 48

typedef struct placement {
    const fm_mesh *mesh;
    float unit;
    const char *fn; /* the function the caller called, for messages */
    fm_error *err;
    char names[MUSCLE_MAX][NAME_SIZE];
    char groups[2][NAME_SIZE];
} placement;

/* The landmark's rest position, and its vertex when `vertex` is not NULL. */
static fm_result landmark(placement *p, const char *name, const char *suffix, double out[3],
                          uint32_t *vertex)
{
    char full[NAME_SIZE];
    snprintf(full, sizeof full, "%s%s", name, suffix);
    out[0] = out[1] = out[2] = 0.0;
    uint32_t v;
    if (fm_mesh_find_landmark(p->mesh, full, &v) != FM_OK)
        return fm__fail(p->err, FM_ERR_NOT_FOUND, "%s: the mesh has no landmark '%s'", p->fn, full);
    if (vertex)
        *vertex = v;
    out[0] = p->mesh->x[v];
    out[1] = p->mesh->y[v];
    out[2] = p->mesh->z[v];
    return FM_OK;
}

static fm_result place_table_muscle(placement *p, const placed_muscle *t, int side,
                                    fm_muscle_desc *d, char name[NAME_SIZE])
{
    const char *suffix = t->paired ? (side ? "_r" : "_l") : "";
    double mirror = side ? -1.0 : 1.0, at[3];
    fm_result r = landmark(p, t->anchor, suffix, at, NULL);
    if (r != FM_OK)
        return r;
    snprintf(name, NAME_SIZE, "%s%s", t->name, suffix);
    fm_muscle_desc_default(d, t->kind);
    d->name = name;
    for (int i = 0; i < 3; i++) {
        double m = i == 0 ? mirror : 1.0;
        d->origin[i] = (float)(at[i] + m * percent(t->offset[i]) * p->unit);
        d->target[i] = (float)(d->origin[i] + m * percent(t->pull[i]) * p->unit);
        d->gain[i] = percent(t->gain[i]);
    }
    d->radius = percent(t->radius) * p->unit;
    d->weight_group = t->mask;
    d->max_activation = ACTIVATION_MAX;
    if (t->paired) {
        d->side = side ? FM_SIDE_RIGHT : FM_SIDE_LEFT;
        d->side_plane_x = 0.0f;
    }
    return FM_OK;
}

/* The upper lid's rotation. Both lid margins lie on a circle about the eye's axis (a line along
 * x at the height of the eye corners): its centre is the point on that line equidistant from the
 * upper and lower margin midpoints, and closing the lid turns the upper margin onto the lower
 * one, by the angle between them at that centre (divided by the margin's own weight). */
static fm_result place_eyelid(placement *p, int side, fm_muscle_desc *d, char name[NAME_SIZE],
                              char group[NAME_SIZE])
{
    const char *suffix = side ? "_r" : "_l";
    double up[3], low[3], inner[3], outer[3];
    uint32_t v = 0;
    fm_result r = landmark(p, "eyelid_upper_mid", suffix, up, &v);
    if (r == FM_OK)
        r = landmark(p, "eyelid_lower_mid", suffix, low, NULL);
    if (r == FM_OK)
        r = landmark(p, "eye_inner", suffix, inner, NULL);
    if (r == FM_OK)
        r = landmark(p, "eye_outer", suffix, outer, NULL);
    if (r != FM_OK)
        return r;
    snprintf(group, NAME_SIZE, "eyelid_upper%s", suffix);
    uint32_t g;
    if (fm_mesh_find_group(p->mesh, group, &g) != FM_OK)
        return fm__fail(p->err, FM_ERR_NOT_FOUND, "%s: the mesh has no vertex group '%s'", p->fn,
                        group);
    double weight = fm__group_weight(&p->mesh->groups[g], v);
    double cy = 0.5 * (inner[1] + outer[1]);
    double uy = up[1] - cy, ly = low[1] - cy;
    if (!(weight > 0.0) || fabs(up[2] - low[2]) < 1e-9)
        return fm__fail(p->err, FM_ERR_RANGE, "%s: the lid margins of eye%s do not define its axis",
                        p->fn, suffix);
    double cz = (uy * uy - ly * ly + up[2] * up[2] - low[2] * low[2]) / (2.0 * (up[2] - low[2]));
    double closure = atan2(uy, up[2] - cz) - atan2(ly, low[2] - cz);
    snprintf(name, NAME_SIZE, "eyelid_upper%s", suffix);
    fm_muscle_desc_default(d, FM_MUSCLE_ROTATION);
    d->name = name;
    d->pivot[0] = (float)up[0];
    d->pivot[1] = (float)cy;
    d->pivot[2] = (float)cz;
    d->angle_per_unit = (float)(closure / weight);
    d->weight_group = group;
    d->min_activation = EYELID_OPEN;
    d->max_activation = 1.0f;
    return FM_OK;
}

static fm_result place_muscles(placement *p, fm_muscle_desc *out, uint32_t *count)
{
    double left[3], right[3];
    fm_result r = landmark(p, "eye_centre", "_l", left, NULL);
    if (r == FM_OK)
        r = landmark(p, "eye_centre", "_r", right, NULL);
    if (r != FM_OK)
        return r;
    p->unit = (float)fabs(left[0] - right[0]);
    uint32_t n = 0;
    for (size_t i = 0; i < MUSCLE_ROWS && r == FM_OK; i++)
        for (int side = 0; side <= MUSCLES[i].paired && r == FM_OK; side++, n++)
            r = place_table_muscle(p, &MUSCLES[i], side, &out[n], p->names[n]);
    for (int side = 0; side < 2 && r == FM_OK; side++, n++)
        r = place_eyelid(p, side, &out[n], p->names[n], p->groups[side]);
    if (r != FM_OK)
        return r;
    double nose[3];
    r = landmark(p, "nose_tip", "", nose, NULL);
    if (r != FM_OK)
        return r;
    fm_muscle_desc *jaw = &out[n++];
    fm_muscle_desc_default(jaw, FM_MUSCLE_ROTATION);
    jaw->name = "jaw";
    for (int i = 0; i < 3; i++)
        jaw->pivot[i] = (float)(nose[i] + JAW_PIVOT_OFFSET[i] * p->unit);
    jaw->pivot[0] = 0.0f;
    jaw->angle_per_unit = JAW_ANGLE;
    jaw->weight_group = "jaw";
    *count = n;
    return FM_OK;
}

/* ---- action units ------------------------------------------------------------------------ */

typedef struct channel {
    const char *muscle; /* paired rows: the base name, sided when expanded */
    float weight;
} channel;

typedef struct facs_row {
    uint32_t number;
    const char *description;
    int paired; /* gives AU<n>, AU<n>L and AU<n>R */
    channel channels[6];
} facs_row;

static const facs_row FACS[] = {
    {1, "inner brow raiser", 1, {{"frontalis_inner", 1.0f}}},
    {2, "outer brow raiser", 1, {{"frontalis_outer", 1.0f}}},
    {4, "brow lowerer", 1, {{"corrugator", 1.0f}}},
    {5, "upper lid raiser", 1, {{"eyelid_upper", -0.35f}}},
    {6, "cheek raiser", 1, {{"orbicularis_oculi", 0.7f}, {"zygomatic_major", 0.15f}}},
    {7, "lid tightener", 1, {{"orbicularis_oculi", 0.5f}, {"eyelid_upper", 0.25f}}},
    {9, "nose wrinkler", 1, {{"levator_labii_alaeque_nasi", 1.0f}, {"corrugator", 0.2f}}},
    {10, "upper lip raiser", 1, {{"levator_labii_superioris", 1.0f}}},
    {12, "lip corner puller", 1, {{"zygomatic_major", 1.0f}}},
    {14, "dimpler", 1, {{"buccinator", 1.0f}}},
    {15, "lip corner depressor", 1, {{"depressor_anguli_oris", 1.0f}}},
    {16, "lower lip depressor", 1, {{"depressor_labii_inferioris", 1.0f}}},
    {17, "chin raiser", 0, {{"mentalis", 1.0f}}},
    {18, "lip pucker", 0, {{"orbicularis_oris", 1.0f}}},
    {20, "lip stretcher", 1, {{"risorius", 1.0f}}},
    {22,
     "lip funneler",
     0,
     {{"orbicularis_oris", 0.6f},
      {"depressor_labii_inferioris_l", 0.35f},
      {"depressor_labii_inferioris_r", 0.35f},
      {"levator_labii_superioris_l", 0.3f},
      {"levator_labii_superioris_r", 0.3f}}},
    {23, "lip tightener", 0, {{"orbicularis_oris", 0.45f}, {"mentalis", 0.2f}}},
    {24, "lip pressor", 0, {{"orbicularis_oris", 0.3f}, {"mentalis", 0.5f}}},
    {25,
     "lips part",
     0,
     {{"depressor_labii_inferioris_l", 0.5f},
      {"depressor_labii_inferioris_r", 0.5f},
      {"levator_labii_superioris_l", 0.25f},
      {"levator_labii_superioris_r", 0.25f}}},
    {26, "jaw drop", 0, {{"jaw", 0.5f}}},
    {27, "mouth stretch", 0, {{"jaw", 1.0f}}},
    {43, "eyes closed", 1, {{"eyelid_upper", 1.0f}}},
    {45, "blink", 1, {{"eyelid_upper", 1.0f}}},
    {46, "wink", 1, {{"eyelid_upper", 1.0f}}},
};

#define FACS_ROWS (sizeof FACS / sizeof FACS[0])
#define ROW_CHANNELS (sizeof FACS[0].channels / sizeof FACS[0].channels[0])
#define CHANNELS_MAX (2 * ROW_CHANNELS) /* a paired row's bilateral form drives both sides */

typedef struct facs_units {
    fm_action_unit_desc units[3 * FACS_ROWS];
    char names[3 * FACS_ROWS][16];
    char descriptions[3 * FACS_ROWS][NAME_SIZE];
    char muscle_names[3 * FACS_ROWS][CHANNELS_MAX][NAME_SIZE];
    const char *muscles[3 * FACS_ROWS][CHANNELS_MAX];
    float weights[3 * FACS_ROWS][CHANNELS_MAX];
} facs_units;

/* Expands the table: a paired row's bilateral form drives both sides' muscles, its L and R
 * forms one side's. */
static uint32_t expand_facs(facs_units *f)
{
    uint32_t n = 0;
    for (size_t i = 0; i < FACS_ROWS; i++) {
        const facs_row *row = &FACS[i];
        for (int form = 0; form <= 2 * row->paired; form++, n++) {
            static const char *const letter[3] = {"", "L", "R"}, *const word[3] = {"", " (left)",
                                                                                   " (right)"};
            fm_action_unit_desc *u = &f->units[n];
            fm_action_unit_desc_default(u);
            snprintf(f->names[n], sizeof f->names[n], "AU%u%s", (unsigned)row->number,
                     letter[form]);
            snprintf(f->descriptions[n], sizeof f->descriptions[n], "%s%s", row->description,
                     word[form]);
            u->name = f->names[n];
            u->description = f->descriptions[n];
            u->number = row->number;
            u->side = form == 0 ? FM_SIDE_BOTH : (form == 1 ? FM_SIDE_LEFT : FM_SIDE_RIGHT);
            uint32_t c = 0;
            for (size_t k = 0; k < ROW_CHANNELS && row->channels[k].muscle; k++) {
                for (int s = 0; s < 2; s++) {
                    if (row->paired && form != 0 && form != s + 1)
                        continue;
                    if (!row->paired && s == 1)
                        continue;
                    snprintf(f->muscle_names[n][c], sizeof f->muscle_names[n][c], "%s%s",
                             row->channels[k].muscle, row->paired ? (s ? "_r" : "_l") : "");
                    f->muscles[n][c] = f->muscle_names[n][c];
                    f->weights[n][c] = row->channels[k].weight;
                    c++;
                }
            }
            u->muscles = f->muscles[n];
            u->weights = f->weights[n];
            u->channel_count = c;
        }
    }
    return n;
}

/* ---- the rig ----------------------------------------------------------------------------- */

void fm_default_rig_desc_default(fm_default_rig_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
    desc->mode = FM_COMBINE_ADDITIVE;
}

fm_result fm_rig_create_default(const fm_default_rig_desc *desc, fm_rig **out, fm_error *err)
{
    return fm__rig_create_default(desc, out, err, "fm_rig_create_default");
}

/* Reads and checks the caller's descriptor into *d. */
static fm_result read_default_desc(const fm_default_rig_desc *desc, fm_default_rig_desc *d,
                                   const char *fn, fm_error *err)
{
    fm_default_rig_desc_default(d);
    fm_result r = fm__desc_read(err, fn, "desc", d, sizeof *d, desc);
    if (r != FM_OK)
        return r;
    if (d->mode != FM_COMBINE_ADDITIVE && d->mode != FM_COMBINE_SEQUENTIAL)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: mode %d is not an fm_combine_mode", fn,
                        (int)d->mode);
    if (d->detail > 3)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: detail must be 0 (default), 1, 2 or 3 (got %u)", fn,
                        (unsigned)d->detail);
    return FM_OK;
}

fm_result fm__rig_create_default(const fm_default_rig_desc *desc, fm_rig **out, fm_error *err,
                                 const char *fn)
{
    if (out)
        *out = NULL;
    if (!out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out must not be NULL", fn);
    fm_default_rig_desc d;
    fm_result r = read_default_desc(desc, &d, fn, err);
    if (r != FM_OK)
        return r;
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    fm_builtin_face_desc fd;
    fm_builtin_face_desc_default(&fd);
    fd.detail = d.detail;
    fd.allocator = d.allocator;
    fm_mesh *mesh = NULL;
    fm_muscles *muscles = NULL;
    fm_error inner;
    r = fm_builtin_face_create(&fd, &mesh, &inner);
    if (r != FM_OK)
        return fm__fail_from(err, r, fn, &inner);

    /* The tables' expansion is a few kilobytes of names: scratch, freed before returning. */
    typedef struct scratch {
        placement place;
        fm_muscle_desc muscles[MUSCLE_MAX];
        facs_units facs;
    } scratch;
    scratch *s = fm__calloc(&a, 1, sizeof *s);
    if (!s) {
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
        goto cleanup;
    }
    s->place.mesh = mesh;
    s->place.fn = fn;
    s->place.err = err;
    uint32_t count = 0;
    r = place_muscles(&s->place, s->muscles, &count);
    if (r != FM_OK)
        goto cleanup;
    fm_muscles_desc md;
    fm_muscles_desc_default(&md);
    md.mode = d.mode;
    md.muscles = s->muscles;
    md.muscle_count = count;
    md.allocator = d.allocator;
    uint32_t culprit;
    r = fm__muscles_create(mesh, &md, &muscles, err, fn, &culprit);
    if (r != FM_OK)
        goto cleanup;
    fm_rig_desc rd;
    fm_rig_desc_default(&rd);
    rd.muscles = muscles;
    rd.action_units = s->facs.units;
    rd.action_unit_count = expand_facs(&s->facs);
    rd.allocator = d.allocator;
    r = fm__rig_create(&rd, mesh, muscles, out, err, fn);

cleanup:
    fm__free(&a, s, sizeof *s);
    if (r != FM_OK) {
        fm_muscles_destroy(muscles);
        fm_mesh_destroy(mesh);
    }
    return r;
}
