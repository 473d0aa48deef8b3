/* The default rig: its muscles placed from a face's landmarks, and the FACS action units mapped
 * onto them. fm_rig_create_from_landmarks places them on any mesh (landmark_rig.c); the default
 * rig is that on the built-in face.
 *
 * Every muscle is placed relative to a landmark, in the face's frame (face_frame.h: left, up,
 * forward) with offsets and sizes in percent of the distance between the eye centres, so the
 * whole placement reads from the two tables below, one row per muscle. Paired muscles are given
 * for the subject's left and mirrored for the right. */
#include "default_rig.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "alloc.h"
#include "error.h"
#include "muscle.h"
#include "rig.h"

/* ---- muscles ----------------------------------------------------------------------------- */

typedef struct placed_muscle {
    const char *name; /* paired muscles get _l and _r */
    int32_t kind;     /* FM_MUSCLE_LINEAR or FM_MUSCLE_SPHINCTER */
    int paired;
    fm__landmark_id anchor; /* a paired muscle's: the left form's */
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
#define MOUTH_CORNER FM__LM_MOUTH_CORNER_L
#define EYE_INNER FM__LM_EYE_INNER_L
#define BROW_INNER FM__LM_BROW_INNER_L
#define BROW_OUTER FM__LM_BROW_OUTER_L
#define EYE_CENTRE FM__LM_EYE_CENTRE_L
#define LIP_UPPER_MID FM__LM_LIP_UPPER_MID
#define CHIN FM__LM_CHIN
/* clang-format off */
static const placed_muscle MUSCLES[] = {
    /* name                        kind       2x anchor           offset          pull             R   gain            mask */
    {"zygomatic_major",            LINEAR,    1, MOUTH_CORNER,   {  0,   0,  0}, { 10,  11,  -3}, 42, {  0,  0,   0}, "skin"},
    {"risorius",                   LINEAR,    1, MOUTH_CORNER,   {  2,   0,  0}, { 12,   0,  -3}, 36, {  0,  0,   0}, "skin"},
    {"depressor_anguli_oris",      LINEAR,    1, MOUTH_CORNER,   {  2,  -5,  0}, {  3, -11,   0}, 36, {  0,  0,   0}, "skin"},
    {"levator_labii_superioris",   LINEAR,    1, MOUTH_CORNER,   {-15,   8,  3}, {  1,  10,   2}, 30, {  0,  0,   0}, "maxilla"},
    {"levator_labii_alaeque_nasi", LINEAR,    1, EYE_INNER,      { -5, -55, 10}, {  0,   9,   1}, 30, {  0,  0,   0}, "maxilla"},
    {"depressor_labii_inferioris", LINEAR,    1, MOUTH_CORNER,   {-15,  -6,  0}, {  2,  -9,   1}, 32, {  0,  0,   0}, "jaw"},
    {"buccinator",                 LINEAR,    1, MOUTH_CORNER,   {  5,   0, -5}, {  7,   0,  -6}, 30, {  0,  0,   0}, "skin"},
    {"frontalis_inner",            LINEAR,    1, BROW_INNER,     {  0,  15,  0}, {  0,  14,   0}, 55, {  0,  0,   0}, "skin_but_lid_margins"},
    {"frontalis_outer",            LINEAR,    1, BROW_OUTER,     {  0,  15,  0}, {  0,  14,   0}, 55, {  0,  0,   0}, "skin_but_lid_margins"},
    {"corrugator",                 LINEAR,    1, BROW_INNER,     {  2,  -2,  0}, { -9,  -6,   0}, 35, {  0,  0,   0}, "skin_but_lid_margins"},
    {"orbicularis_oculi",          SPHINCTER, 1, EYE_CENTRE,     {  0,   0,  0}, {  0,   0,   0}, 62, { 10, 30,   0}, "skin_but_lid_margins"},
    {"orbicularis_oris",           SPHINCTER, 0, LIP_UPPER_MID,  {  0,   0,  0}, {  0,   0, -25}, 60, { 60, 30, -50}, "skin"},
    {"mentalis",                   LINEAR,    0, CHIN,           {  0,   5,  0}, {  0,   8,   3}, 40, {  0,  0,   0}, "jaw"},
};
/* clang-format on */
#undef LINEAR
#undef SPHINCTER
#undef MOUTH_CORNER
#undef EYE_INNER
#undef BROW_INNER
#undef BROW_OUTER
#undef EYE_CENTRE
#undef LIP_UPPER_MID
#undef CHIN

#define MUSCLE_ROWS (sizeof MUSCLES / sizeof MUSCLES[0])

/* A table percentage as a fraction. The division is correctly rounded, so 15 gives exactly the
 * float 0.15f: the placement is the same, bit for bit, as with the fractions written out. */
static float percent(int value) { return (float)value / 100.0f; }

/* The jaw turns about the left axis through a point behind and above the mouth (near the jaw
 * joints), placed from the nose tip in frame units and moved onto the mid-plane; the lids turn
 * about their eye's axis (below). */
static const double JAW_PIVOT_OFFSET[3] = {0.0, 0.23, -1.56};
#define JAW_ANGLE 0.38f     /* radians, mouth fully open */
#define ACTIVATION_MAX 1.5f /* headroom for several action units driving one muscle */
#define EYELID_OPEN (-0.5f) /* the lid raiser can lift the lid half a closure past rest */
#define STILL_LID_RADIUS 0.05 /* eye distances: the reach of a lid that cannot close */

static void to_float3(const double in[3], float out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = (float)in[i];
}

/* Gaze: each eyeball turns about its centre, sideways about the up axis and up or down about
 * the left one, within limits of about a human's comfortable range. */
#define GAZE_SIDEWAYS 0.6108652f /* 35 degrees */
#define GAZE_UP_DOWN 0.5235988f  /* 30 degrees */
/* The tongue, placed from its tip (in eye distances): raising it lays the tip on the ridge
 * behind the upper teeth; putting it out brings the tip past the lower lip. */
#define TONGUE_REACH 0.45         /* radius of the two tongue muscles */
#define TONGUE_RIDGE_UP 0.06      /* the ridge: this far above the upper incisal edge ... */
#define TONGUE_RIDGE_BACK 0.10    /* ... and this far behind it */
#define TONGUE_OUT_PAST_LIP 0.08  /* the tip out this far in front of the lower lip */

/* Each table row once or twice (paired), the three rotations beside the table, the two lip
 * seal muscles, the two lid correctives, four gaze rotations and two tongue muscles. */
#define MUSCLE_MAX (2 * MUSCLE_ROWS + 13)

/* What the placement reads, and the names it makes (the muscle descriptors point at them). */
typedef struct fm__placement {
    const fm_mesh *mesh; /* with its groups, the inferred ones included */
    const fm__face_frame *frame;
    const fm__face_landmarks *landmarks;
    fm__lid_fit lid[2];
    fm__lip_seal seal;
    char names[MUSCLE_MAX][FM__NAME_SIZE];
    char masks[MUSCLE_MAX][FM__NAME_SIZE];
    char groups[2][FM__NAME_SIZE];
} fm__placement;

/* A table row's muscle: anchor, offset and pull in frame units (left mirrored on the right),
 * masked by the sided half of its group so that the two sides add up on the midline. */
static void place_table_muscle(const fm__placement *p, const placed_muscle *t, int side,
                               fm_muscle_desc *d, char name[FM__NAME_SIZE],
                               char mask[FM__NAME_SIZE])
{
    const char *suffix = t->paired ? (side ? "_r" : "_l") : "";
    double mirror = side ? -1.0 : 1.0;
    fm__landmark_id anchor = (fm__landmark_id)(t->anchor + (t->paired ? side : 0));
    const double *at = p->landmarks->at[anchor];
    double off[3], pull[3], o[3], q[3];
    for (int k = 0; k < 3; k++) {
        double m = k == 0 ? mirror : 1.0;
        off[k] = m * percent(t->offset[k]);
        pull[k] = m * percent(t->pull[k]);
    }
    snprintf(name, FM__NAME_SIZE, "%s%s", t->name, suffix);
    snprintf(mask, FM__NAME_SIZE, "%s%s", t->mask, suffix);
    fm_muscle_desc_default(d, t->kind);
    d->name = name;
    fm__frame_direction(p->frame, off, q);
    for (int i = 0; i < 3; i++)
        o[i] = at[i] + p->frame->scale * q[i];
    to_float3(o, d->origin);
    fm__frame_direction(p->frame, pull, q);
    for (int i = 0; i < 3; i++)
        d->target[i] = (float)(d->origin[i] + p->frame->scale * q[i]);
    for (int k = 0; k < 3; k++)
        d->gain[k] = percent(t->gain[k]);
    /* A sphincter's gains act along the face's axes, whatever way the mesh faces. */
    for (int k = 0; k < 3; k++)
        for (int i = 0; i < 3; i++)
            d->gain_axes[3 * k + i] = (float)p->frame->axis[k][i];
    d->radius = (float)(percent(t->radius) * p->frame->scale);
    d->weight_group = mask;
    d->max_activation = ACTIVATION_MAX;
}

/* The upper lid's rotation when the mesh has its own eyelid_upper group: both lid margins lie
 * on a circle about the eye's axis (a line along the left axis at the height of the eye
 * corners): its centre is the point on that line equidistant from the upper and lower margin
 * midpoints, and closing the lid turns the upper margin onto the lower one, by the angle
 * between them at that centre (divided by the margin's own weight). */
static fm_result fit_painted_lid(const fm__placement *p, int side, const fm__group *group,
                                 fm__lid_fit *fit, fm_error *err, const char *fn)
{
    const fm__face_landmarks *lm = p->landmarks;
    double q[4][3]; /* frame coordinates: upper mid, lower mid, inner and outer corner */
    fm__frame_local(p->frame, lm->at[FM__LM_EYELID_UPPER_MID_L + side], q[0]);
    fm__frame_local(p->frame, lm->at[FM__LM_EYELID_LOWER_MID_L + side], q[1]);
    fm__frame_local(p->frame, lm->at[FM__LM_EYE_INNER_L + side], q[2]);
    fm__frame_local(p->frame, lm->at[FM__LM_EYE_OUTER_L + side], q[3]);
    double weight = fm__group_weight(group, lm->vertex[FM__LM_EYELID_UPPER_MID_L + side]);
    double cy = 0.5 * (q[2][1] + q[3][1]);
    double uy = q[0][1] - cy, ly = q[1][1] - cy;
    if (!(weight > 0.0) || fabs(q[0][2] - q[1][2]) < 1e-9)
        return fm__fail(err, FM_ERR_RANGE, "%s: the lid margins of eye%s do not define its axis",
                        fn, side ? "_r" : "_l");
    double cz = (uy * uy - ly * ly + q[0][2] * q[0][2] - q[1][2] * q[1][2]) /
                (2.0 * (q[0][2] - q[1][2]));
    double centre[3] = {q[0][0], cy, cz};
    fm__frame_world(p->frame, centre, fit->pivot);
    memcpy(fit->axis, p->frame->axis[0], sizeof fit->axis);
    fit->closure = (atan2(uy, q[0][2] - cz) - atan2(ly, q[1][2] - cz)) / weight;
    fit->closed_gap = 0.0;
    fit->valid = 1;
    return FM_OK;
}

/* Solves the n x n system a x = b in place (Gaussian elimination, partial pivoting). Returns 0
 * when the matrix is singular to working precision. */
static int solve_small(double *a, double *b, int n)
{
    for (int c = 0; c < n; c++) {
        int best = c;
        for (int r = c + 1; r < n; r++)
            if (fabs(a[r * n + c]) > fabs(a[best * n + c]))
                best = r;
        if (!(fabs(a[best * n + c]) > 1e-12))
            return 0;
        for (int k = 0; k < n; k++) {
            double t = a[c * n + k];
            a[c * n + k] = a[best * n + k];
            a[best * n + k] = t;
        }
        double t = b[c];
        b[c] = b[best];
        b[best] = t;
        for (int r = c + 1; r < n; r++) {
            double f = a[r * n + c] / a[c * n + c];
            for (int k = c; k < n; k++)
                a[r * n + k] -= f * a[c * n + k];
            b[r] -= f * b[c];
        }
    }
    for (int c = n - 1; c >= 0; c--) {
        for (int k = c + 1; k < n; k++)
            b[c] -= a[c * n + k] * b[k];
        b[c] /= a[c * n + c];
    }
    return 1;
}

/* The centre of the sphere nearest to a group's rest vertices, in frame units about the frame's
 * origin (least squares of |q|^2 = 2 c.q + k, linear in c and k): a whole eyeball or a cap of
 * one gives its centre. Returns 0 for fewer than four vertices or ones on a plane. */
static int fit_sphere(const fm__placement *p, const fm__group *group, double centre[3])
{
    double a[16] = {0}, b[4] = {0};
    for (uint32_t i = 0; i < group->count; i++) {
        uint32_t v = group->vertices[i];
        double w[3] = {p->mesh->x[v], p->mesh->y[v], p->mesh->z[v]}, q[3];
        fm__frame_local(p->frame, w, q);
        double row[4] = {2.0 * q[0], 2.0 * q[1], 2.0 * q[2], 1.0};
        double rhs = q[0] * q[0] + q[1] * q[1] + q[2] * q[2];
        for (int r = 0; r < 4; r++) {
            for (int c = 0; c < 4; c++)
                a[4 * r + c] += row[r] * row[c];
            b[r] += row[r] * rhs;
        }
    }
    if (group->count < 4 || !solve_small(a, b, 4))
        return 0;
    double r2 = b[3] + b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    if (!(r2 > 1e-6)) /* a radius under 0.1% of the eye distance: points, not a ball */
        return 0;
    fm__frame_world(p->frame, b, centre);
    return 1;
}

/* The gaze rotations of one eye, where the mesh has its eyeball: eye_yaw (positive turns the
 * eye to the subject's left) and eye_pitch (positive turns it up) about the ball's centre. */
static uint32_t place_gaze(fm__placement *p, int side, fm_muscle_desc *out, uint32_t n)
{
    const char *suffix = side ? "_r" : "_l";
    char *group = p->masks[n];
    snprintf(group, FM__NAME_SIZE, "eyeball%s", suffix);
    uint32_t g;
    double centre[3];
    if (fm_mesh_find_group(p->mesh, group, &g) != FM_OK ||
        !fit_sphere(p, &p->mesh->groups[g], centre))
        return 0;
    for (int k = 0; k < 2; k++) {
        fm_muscle_desc *d = &out[n + (uint32_t)k];
        char *name = p->names[n + (uint32_t)k];
        snprintf(name, FM__NAME_SIZE, "%s%s", k ? "eye_pitch" : "eye_yaw", suffix);
        fm_muscle_desc_default(d, FM_MUSCLE_ROTATION);
        d->name = name;
        to_float3(centre, d->pivot);
        to_float3(centre, d->origin);
        /* Turning about up moves forward toward left; about -left (= right) it moves up. */
        double sign = k ? -1.0 : 1.0;
        for (int i = 0; i < 3; i++)
            d->axis[i] = (float)(sign * p->frame->axis[k ? 0 : 1][i]);
        d->angle_per_unit = k ? GAZE_UP_DOWN : GAZE_SIDEWAYS;
        d->weight_group = group;
        d->min_activation = -1.0f;
        d->max_activation = 1.0f;
    }
    return 2;
}

/* The tongue's two muscles, where the mesh has a tongue group and a tongue_tip landmark. */
static uint32_t place_tongue(fm__placement *p, fm_muscle_desc *out, uint32_t n)
{
    uint32_t g, tip, teeth;
    if (fm_mesh_find_group(p->mesh, "tongue", &g) != FM_OK ||
        fm_mesh_find_landmark(p->mesh, "tongue_tip", &tip) != FM_OK)
        return 0;
    double at[3] = {p->mesh->x[tip], p->mesh->y[tip], p->mesh->z[tip]};
    double q_tip[3], q_lip[3], q_ridge[3], target[2][3];
    fm__frame_local(p->frame, at, q_tip);
    fm__frame_local(p->frame, p->landmarks->at[FM__LM_LIP_LOWER_MID], q_lip);
    if (fm_mesh_find_landmark(p->mesh, "teeth_upper_mid", &teeth) == FM_OK) {
        double edge[3] = {p->mesh->x[teeth], p->mesh->y[teeth], p->mesh->z[teeth]};
        fm__frame_local(p->frame, edge, q_ridge);
    } else { /* no teeth: the ridge is above the tip, at the mouth line */
        fm__frame_local(p->frame, p->landmarks->at[FM__LM_LIP_UPPER_MID], q_ridge);
        q_ridge[2] = q_tip[2] + TONGUE_RIDGE_BACK;
    }
    q_ridge[1] += TONGUE_RIDGE_UP;
    q_ridge[2] -= TONGUE_RIDGE_BACK;
    q_ridge[0] = q_tip[0];
    double q_out[3] = {q_tip[0], 0.5 * (q_tip[1] + q_lip[1]), q_lip[2] + TONGUE_OUT_PAST_LIP};
    fm__frame_world(p->frame, q_ridge, target[0]);
    fm__frame_world(p->frame, q_out, target[1]);
    static const char *const names[2] = {"tongue_raise", "tongue_out"};
    for (int k = 0; k < 2; k++) {
        fm_muscle_desc *d = &out[n + (uint32_t)k];
        fm_muscle_desc_default(d, FM_MUSCLE_LINEAR);
        d->name = names[k];
        to_float3(at, d->origin);
        to_float3(target[k], d->target);
        d->radius = (float)(TONGUE_REACH * p->frame->scale);
        d->weight_group = "tongue";
        d->min_activation = 0.0f;
        d->max_activation = 1.0f;
    }
    return 2;
}

static fm_result place_muscles(fm__placement *p, fm_muscle_desc *out, uint32_t *count,
                               fm_error *err, const char *fn)
{
    uint32_t n = 0;
    for (size_t i = 0; i < MUSCLE_ROWS; i++)
        for (int side = 0; side <= MUSCLES[i].paired; side++, n++)
            place_table_muscle(p, &MUSCLES[i], side, &out[n], p->names[n], p->masks[n]);
    for (int side = 0; side < 2; side++) {
        const char *suffix = side ? "_r" : "_l";
        snprintf(p->groups[side], FM__NAME_SIZE, "eyelid_upper%s", suffix);
        fm__lid_fit fit = p->lid[side];
        uint32_t g;
        fm_muscle_desc *d = &out[n];
        snprintf(p->names[n], FM__NAME_SIZE, "eyelid_upper%s", suffix);
        if (fm_mesh_find_group(p->mesh, p->groups[side], &g) != FM_OK) {
            /* No lid geometry: a lid that stays still (angle 0, a small falloff at the upper
             * mid), so that the lid units, expressions and visemes still build; the report
             * says the lid cannot close. */
            fm_muscle_desc_default(d, FM_MUSCLE_ROTATION);
            d->name = p->names[n];
            const double *mid = p->landmarks->at[FM__LM_EYELID_UPPER_MID_L + side];
            to_float3(mid, d->origin);
            to_float3(mid, d->pivot);
            to_float3(p->frame->axis[0], d->axis);
            d->radius = (float)(STILL_LID_RADIUS * p->frame->scale);
            d->angle_per_unit = 0.0f;
            d->min_activation = EYELID_OPEN;
            d->max_activation = 1.0f;
            n++;
            continue;
        }
        if (!fit.valid) {
            fm_result r = fit_painted_lid(p, side, &p->mesh->groups[g], &fit, err, fn);
            if (r != FM_OK)
                return r;
        }
        fm_muscle_desc_default(d, FM_MUSCLE_ROTATION);
        d->name = p->names[n];
        to_float3(fit.pivot, d->pivot);
        to_float3(fit.axis, d->axis);
        d->angle_per_unit = (float)fit.closure;
        d->weight_group = p->groups[side];
        d->min_activation = EYELID_OPEN;
        d->max_activation = 1.0f;
        n++;
    }
    /* The jaw: from the nose tip, then onto the mid-plane. */
    double q[3], pivot[3], lateral = 0.0;
    fm__frame_direction(p->frame, JAW_PIVOT_OFFSET, q);
    for (int i = 0; i < 3; i++)
        pivot[i] = p->landmarks->at[FM__LM_NOSE_TIP][i] + p->frame->scale * q[i];
    for (int i = 0; i < 3; i++)
        lateral += (pivot[i] - p->frame->origin[i]) * p->frame->axis[0][i];
    fm_muscle_desc *jaw = &out[n++];
    fm_muscle_desc_default(jaw, FM_MUSCLE_ROTATION);
    jaw->name = "jaw";
    for (int i = 0; i < 3; i++) {
        jaw->pivot[i] = (float)(pivot[i] - lateral * p->frame->axis[0][i]);
        jaw->axis[i] = (float)p->frame->axis[0][i];
    }
    jaw->angle_per_unit = JAW_ANGLE;
    /* jaw_bone: the jaw's weights with the parts inside that move with it (teeth, tongue). */
    uint32_t bone;
    jaw->weight_group = fm_mesh_find_group(p->mesh, "jaw_bone", &bone) == FM_OK ? "jaw_bone" : "jaw";
    /* Lips apart at rest: two linear muscles that bring them together (infer_groups.h). */
    static const char *const seal_names[2] = {"lip_seal_upper", "lip_seal_lower"};
    for (int k = 0; k < 2 && p->seal.valid; k++) {
        uint32_t g;
        if (fm_mesh_find_group(p->mesh, seal_names[k], &g) != FM_OK)
            continue; /* nothing of that lip to move */
        const double *pull = k ? p->seal.pull_lower : p->seal.pull_upper;
        fm_muscle_desc *d = &out[n++];
        fm_muscle_desc_default(d, FM_MUSCLE_LINEAR);
        d->name = seal_names[k];
        to_float3(p->seal.origin, d->origin);
        for (int i = 0; i < 3; i++)
            d->target[i] = (float)(p->seal.origin[i] + pull[i]);
        d->radius = (float)p->seal.radius;
        d->weight_group = seal_names[k];
        d->min_activation = 0.0f;
        d->max_activation = 1.0f;
    }
    /* Lids one rotation cannot close: a linear muscle each, added to the rotation at the same
     * activation (infer_groups.h). Never below 0: the lid raiser (AU5) turns the lid alone. */
    for (int side = 0; side < 2; side++) {
        const fm__lid_fit *fit = &p->lid[side];
        uint32_t g;
        snprintf(p->names[n], FM__NAME_SIZE, "eyelid_fit%s", side ? "_r" : "_l");
        if (!fit->valid || !fit->corrected ||
            fm_mesh_find_group(p->mesh, p->names[n], &g) != FM_OK)
            continue;
        fm_muscle_desc *d = &out[n];
        fm_muscle_desc_default(d, FM_MUSCLE_LINEAR);
        d->name = p->names[n];
        to_float3(fit->fit_origin, d->origin);
        for (int i = 0; i < 3; i++)
            d->target[i] = (float)(fit->fit_origin[i] + fit->fit_pull[i]);
        d->radius = (float)fit->fit_radius;
        d->weight_group = p->names[n];
        d->min_activation = 0.0f;
        d->max_activation = 1.0f;
        n++;
    }
    for (int side = 0; side < 2; side++)
        n += place_gaze(p, side, out, n);
    n += place_tongue(p, out, n);
    *count = n;
    return FM_OK;
}

/* ---- action units ------------------------------------------------------------------------ */

typedef struct channel {
    const char *muscle; /* paired rows: the base name, sided when expanded */
    float weight;
} channel;

/* Muscles placed only on some meshes: channels to them are dropped where they are not. */
static const char *const OPTIONAL_MUSCLES[] = {
    "lip_seal_upper", "lip_seal_lower", "eyelid_fit_l", "eyelid_fit_r", "eye_yaw_l",
    "eye_yaw_r",      "eye_pitch_l",    "eye_pitch_r",  "tongue_raise", "tongue_out"};

typedef struct facs_row {
    uint32_t number;
    const char *description;
    int paired; /* gives AU<n>, AU<n>L and AU<n>R */
    channel channels[6];
} facs_row;

/* The one unit without a FACS number (FACS has none for raising the tongue) is named so. */
#define TONGUE_UP_NAME "tongue_up"

static const facs_row FACS[] = {
    {1, "inner brow raiser", 1, {{"frontalis_inner", 1.0f}}},
    {2, "outer brow raiser", 1, {{"frontalis_outer", 1.0f}}},
    {4, "brow lowerer", 1, {{"corrugator", 1.0f}}},
    {5, "upper lid raiser", 1, {{"eyelid_upper", -0.35f}}},
    {6, "cheek raiser", 1, {{"orbicularis_oculi", 0.7f}, {"zygomatic_major", 0.15f}}},
    /* eyelid_fit (lids one rotation cannot close only) follows the lid rotation's weight. */
    {7,
     "lid tightener",
     1,
     {{"orbicularis_oculi", 0.5f}, {"eyelid_upper", 0.25f}, {"eyelid_fit", 0.25f}}},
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
    /* The lip seal (lips apart at rest only) shuts them at AU24 0.5 (PP) and AU23 1. */
    {23,
     "lip tightener",
     0,
     {{"orbicularis_oris", 0.45f},
      {"mentalis", 0.2f},
      {"lip_seal_upper", 1.0f},
      {"lip_seal_lower", 1.0f}}},
    {24,
     "lip pressor",
     0,
     {{"orbicularis_oris", 0.3f},
      {"mentalis", 0.5f},
      {"lip_seal_upper", 2.0f},
      {"lip_seal_lower", 2.0f}}},
    {25,
     "lips part",
     0,
     {{"depressor_labii_inferioris_l", 0.5f},
      {"depressor_labii_inferioris_r", 0.5f},
      {"levator_labii_superioris_l", 0.25f},
      {"levator_labii_superioris_r", 0.25f}}},
    {26, "jaw drop", 0, {{"jaw", 0.5f}}},
    {27, "mouth stretch", 0, {{"jaw", 1.0f}}},
    {43, "eyes closed", 1, {{"eyelid_upper", 1.0f}, {"eyelid_fit", 1.0f}}},
    {45, "blink", 1, {{"eyelid_upper", 1.0f}, {"eyelid_fit", 1.0f}}},
    {46, "wink", 1, {{"eyelid_upper", 1.0f}, {"eyelid_fit", 1.0f}}},
    /* Gaze (rigs without eyeballs have no such units), with one-eyed forms as ARKit's
     * eyeLook shapes need (AU61L: the left eye turns left). The upper lid follows vertical
     * gaze: up by 0.15 of a closure, down by 0.3. */
    {61, "eyes turn left", 1, {{"eye_yaw", 1.0f}}},
    {62, "eyes turn right", 1, {{"eye_yaw", -1.0f}}},
    {63, "eyes up", 1, {{"eye_pitch", 1.0f}, {"eyelid_upper", -0.15f}}},
    {64, "eyes down", 1, {{"eye_pitch", -1.0f}, {"eyelid_upper", 0.3f}, {"eyelid_fit", 0.3f}}},
    /* The tongue (rigs of a mesh with one): AU19 shows it; the tongue raiser (no FACS number)
     * lays its tip behind the upper teeth, for T, D, N, L and TH. */
    {19, "tongue show", 0, {{"tongue_out", 1.0f}}},
    {0, "tongue raiser", 0, {{"tongue_raise", 1.0f}}},
};

#define FACS_ROWS (sizeof FACS / sizeof FACS[0])
#define ROW_CHANNELS (sizeof FACS[0].channels / sizeof FACS[0].channels[0])
#define CHANNELS_MAX (2 * ROW_CHANNELS) /* a paired row's bilateral form drives both sides */

typedef struct facs_units {
    fm_action_unit_desc units[3 * FACS_ROWS];
    char names[3 * FACS_ROWS][16];
    char descriptions[3 * FACS_ROWS][FM__NAME_SIZE];
    char muscle_names[3 * FACS_ROWS][CHANNELS_MAX][FM__NAME_SIZE];
    const char *muscles[3 * FACS_ROWS][CHANNELS_MAX];
    float weights[3 * FACS_ROWS][CHANNELS_MAX];
} facs_units;

/* Whether a channel to `name` is to be dropped: an optional muscle that was not placed. */
static int missing_optional(const fm_muscle_desc *muscles, uint32_t count, const char *name)
{
    int optional = 0;
    for (size_t i = 0; i < sizeof OPTIONAL_MUSCLES / sizeof OPTIONAL_MUSCLES[0]; i++)
        optional |= strcmp(OPTIONAL_MUSCLES[i], name) == 0;
    for (uint32_t i = 0; i < count && optional; i++)
        if (strcmp(muscles[i].name, name) == 0)
            return 0;
    return optional;
}

/* Expands the table over the placed muscles: a paired row's bilateral form drives both sides'
 * muscles, its L and R forms one side's; optional channels go only to muscles placed. */
static uint32_t expand_facs(facs_units *f, const fm_muscle_desc *muscles, uint32_t muscle_count)
{
    uint32_t n = 0;
    for (size_t i = 0; i < FACS_ROWS; i++) {
        const facs_row *row = &FACS[i];
        for (int form = 0; form <= 2 * row->paired; form++) {
            static const char *const letter[3] = {"", "L", "R"}, *const word[3] = {"", " (left)",
                                                                                   " (right)"};
            fm_action_unit_desc *u = &f->units[n];
            fm_action_unit_desc_default(u);
            if (row->number == 0)
                snprintf(f->names[n], sizeof f->names[n], "%s", TONGUE_UP_NAME);
            else
                snprintf(f->names[n], sizeof f->names[n], "AU%u%s", (unsigned)row->number,
                         letter[form]);
            snprintf(f->descriptions[n], sizeof f->descriptions[n], "%s%s", row->description,
                     word[form]);
            u->name = f->names[n];
            u->description = f->descriptions[n];
            u->number = row->number;
            u->side = form == 0 ? FM_SIDE_BOTH : (form == 1 ? FM_SIDE_LEFT : FM_SIDE_RIGHT);
            uint32_t c = 0;
            int principal = 1; /* the row's first muscle is placed (for its form's sides) */
            for (size_t k = 0; k < ROW_CHANNELS && row->channels[k].muscle; k++) {
                for (int s = 0; s < 2; s++) {
                    if (row->paired && form != 0 && form != s + 1)
                        continue;
                    if (!row->paired && s == 1)
                        continue;
                    snprintf(f->muscle_names[n][c], sizeof f->muscle_names[n][c], "%s%s",
                             row->channels[k].muscle, row->paired ? (s ? "_r" : "_l") : "");
                    if (missing_optional(muscles, muscle_count, f->muscle_names[n][c])) {
                        principal &= k != 0;
                        continue;
                    }
                    f->muscles[n][c] = f->muscle_names[n][c];
                    f->weights[n][c] = row->channels[k].weight;
                    c++;
                }
            }
            u->muscles = f->muscles[n];
            u->weights = f->weights[n];
            u->channel_count = c;
            /* A unit whose own muscle was not placed (gaze without eyeballs, the tongue's without
             * a tongue) is not in this rig, even where it also moves a lid. */
            if (c > 0 && principal)
                n++;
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

fm_result fm__default_rig_build(fm_mesh *mesh, const fm__face_frame *frame,
                                const fm__face_landmarks *landmarks, const fm__lid_fit lid[2],
                                const fm__lip_seal *seal, int32_t mode,
                                const fm_allocator *allocator, fm_rig **out, fm_error *err,
                                const char *fn)
{
    fm_allocator a;
    fm__allocator_resolve(allocator, &a);
    /* The tables' expansion is a few kilobytes of names: scratch, freed before returning. */
    typedef struct scratch {
        fm__placement place;
        fm_muscle_desc muscles[MUSCLE_MAX];
        facs_units facs;
    } scratch;
    scratch *s = fm__calloc(&a, 1, sizeof *s);
    if (!s)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory", fn);
    s->place.mesh = mesh;
    s->place.frame = frame;
    s->place.landmarks = landmarks;
    s->place.lid[0] = lid[0];
    s->place.lid[1] = lid[1];
    if (seal)
        s->place.seal = *seal;
    fm_muscles *muscles = NULL;
    uint32_t count = 0;
    fm_result r = place_muscles(&s->place, s->muscles, &count, err, fn);
    if (r == FM_OK) {
        fm_muscles_desc md;
        fm_muscles_desc_default(&md);
        md.mode = mode;
        md.muscles = s->muscles;
        md.muscle_count = count;
        md.allocator = allocator;
        uint32_t culprit;
        r = fm__muscles_create(mesh, &md, &muscles, err, fn, &culprit);
    }
    if (r == FM_OK) {
        fm_rig_desc rd;
        fm_rig_desc_default(&rd);
        rd.muscles = muscles;
        rd.action_units = s->facs.units;
        rd.action_unit_count = expand_facs(&s->facs, s->muscles, count);
        rd.allocator = allocator;
        r = fm__rig_create(&rd, mesh, muscles, out, err, fn);
    }
    fm__free(&a, s, sizeof *s);
    if (r != FM_OK)
        fm_muscles_destroy(muscles);
    return r;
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
    fm_builtin_face_desc fd;
    fm_builtin_face_desc_default(&fd);
    fd.detail = d.detail;
    fd.allocator = d.allocator;
    fm_mesh *mesh = NULL;
    fm_error inner;
    r = fm_builtin_face_create(&fd, &mesh, &inner);
    if (r != FM_OK)
        return fm__fail_from(err, r, fn, &inner);
    /* The same path as any mesh: the built-in face's own landmarks and painted groups. */
    fm_landmark_rig_desc ld;
    fm_landmark_rig_desc_default(&ld);
    ld.mode = d.mode;
    ld.allocator = d.allocator;
    r = fm__rig_from_landmarks(mesh, &ld, out, err, fn);
    fm_mesh_destroy(mesh);
    return r;
}
