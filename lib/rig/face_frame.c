/* The face frame and the landmarks of a rig from landmarks: which are given, which are
 * inferred, and the checks that tell a face from landmarks that cannot be one. */
#include "face_frame.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "error.h"
#include "landmark_file.h"
#include "rig_report.h"

static const char *const NAMES[FM__LM_COUNT] = {
    "mouth_corner_l",     "mouth_corner_r",     "lip_upper_mid",     "lip_lower_mid",
    "nose_tip",           "chin",               "eye_inner_l",       "eye_inner_r",
    "eye_outer_l",        "eye_outer_r",        "eyelid_upper_mid_l", "eyelid_upper_mid_r",
    "eyelid_lower_mid_l", "eyelid_lower_mid_r", "eye_centre_l",      "eye_centre_r",
    "brow_inner_l",       "brow_inner_r",       "brow_outer_l",      "brow_outer_r",
    "nose_bridge",        "forehead"};

const char *fm__landmark_name(fm__landmark_id id)
{
    return (unsigned)id < FM__LM_COUNT ? NAMES[id] : "";
}

/* The built-in face's head frame is turned from the line between the eyes' and the mouth
 * corners' midpoints by this angle about the left axis (its eye-to-mouth line leans forward by
 * 12.86 degrees from its vertical): with it the frame of the built-in face is its own x, y, z. */
#define HEAD_TILT 0.22452793251626493

/* Where a missing landmark is put, in frame units from another landmark (left components
 * mirrored on the right side); measured on the built-in face's own landmarks. */
typedef struct inferred_offset {
    fm__landmark_id id, from;
    double offset[3]; /* left, up, forward */
} inferred_offset;

static const inferred_offset INFERRED[] = {
    {FM__LM_BROW_INNER_L, FM__LM_EYE_INNER_L, {-0.001, 0.375, 0.240}},
    {FM__LM_BROW_INNER_R, FM__LM_EYE_INNER_R, {-0.001, 0.375, 0.240}},
    {FM__LM_BROW_OUTER_L, FM__LM_EYE_OUTER_L, {0.094, 0.375, -0.110}},
    {FM__LM_BROW_OUTER_R, FM__LM_EYE_OUTER_R, {0.094, 0.375, -0.110}},
};
#define EYE_CENTRE_FORWARD 0.032 /* the front of the eyeball before the corners' midpoint */
static const double NOSE_BRIDGE_AT[3] = {0.0, 0.075, 0.258};
static const double FOREHEAD_AT[3] = {0.0, 0.875, 0.117};

static double dot(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double length(const double a[3]) { return sqrt(dot(a, a)); }

static void midpoint(const double a[3], const double b[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = 0.5 * (a[i] + b[i]);
}

fm_result fm__face_landmarks_gather(const fm_mesh *mesh, const fm__landmark_list *list,
                                    fm__face_landmarks *out, fm__report *report, fm_error *err,
                                    const char *fn)
{
    memset(out, 0, sizeof *out);
    uint32_t given = 0;
    for (int id = 0; id < FM__LM_COUNT; id++) {
        uint32_t v;
        out->vertex[id] = UINT32_MAX;
        if (!fm__landmark_list_find(list, NAMES[id], &v)) {
            if (id < FM__LM_FIRST_OPTIONAL)
                return fm__fail(err, FM_ERR_NOT_FOUND,
                                "%s: the landmark '%s' is missing: give its vertex in "
                                "desc->landmarks or a landmarks file (docs/manual.md, \"Rigging "
                                "your own mesh\")",
                                fn, NAMES[id]);
            continue;
        }
        out->vertex[id] = v;
        out->given[id] = 1;
        out->at[id][0] = mesh->x[v];
        out->at[id][1] = mesh->y[v];
        out->at[id][2] = mesh->z[v];
        given++;
    }
    fm__report_line(report, "landmarks: %u of %u given", (unsigned)given, (unsigned)FM__LM_COUNT);
    return FM_OK;
}

/* The unit vector of v with its component along `unit` removed; 0 when nothing is left. */
static int orthogonal_unit(const double v[3], const double unit[3], double out[3])
{
    double t = dot(v, unit);
    for (int i = 0; i < 3; i++)
        out[i] = v[i] - t * unit[i];
    double n = length(out);
    if (!(n > 0.0) || !isfinite(n))
        return 0;
    for (int i = 0; i < 3; i++)
        out[i] /= n;
    return 1;
}

static void infer_point(fm__face_landmarks *lm, const fm__face_frame *frame, fm__landmark_id id,
                        const double from[3], const double offset[3], fm__report *report)
{
    double p[3];
    fm__frame_direction(frame, offset, p);
    for (int i = 0; i < 3; i++)
        lm->at[id][i] = from[i] + frame->scale * p[i];
    fm__report_line(report, "inferred landmark %s", NAMES[id]);
}

fm_result fm__face_frame_build(fm__face_landmarks *lm, fm__face_frame *frame, fm__report *report,
                               fm_error *err, const char *fn)
{
    /* Left: the sum of every given left-minus-right pair, so no one landmark decides it. */
    static const fm__landmark_id pairs[][2] = {
        {FM__LM_EYE_INNER_L, FM__LM_EYE_INNER_R},   {FM__LM_EYE_OUTER_L, FM__LM_EYE_OUTER_R},
        {FM__LM_MOUTH_CORNER_L, FM__LM_MOUTH_CORNER_R}, {FM__LM_BROW_INNER_L, FM__LM_BROW_INNER_R},
        {FM__LM_BROW_OUTER_L, FM__LM_BROW_OUTER_R}};
    double left[3] = {0.0, 0.0, 0.0};
    for (size_t k = 0; k < sizeof pairs / sizeof pairs[0]; k++)
        if (lm->given[pairs[k][0]] && lm->given[pairs[k][1]])
            for (int i = 0; i < 3; i++)
                left[i] += lm->at[pairs[k][0]][i] - lm->at[pairs[k][1]][i];
    double n = length(left);
    if (!(n > 0.0) || !isfinite(n))
        return fm__fail(err, FM_ERR_RANGE,
                        "%s: the left and right landmarks coincide: no left-right direction", fn);
    for (int i = 0; i < 3; i++)
        left[i] /= n;

    /* Eyes: the given centres, else the corners' midpoints (moved forward below). */
    double eye[2][3];
    int have_centres = lm->given[FM__LM_EYE_CENTRE_L] && lm->given[FM__LM_EYE_CENTRE_R];
    for (int s = 0; s < 2; s++) {
        if (have_centres)
            memcpy(eye[s], lm->at[FM__LM_EYE_CENTRE_L + s], sizeof eye[s]);
        else
            midpoint(lm->at[FM__LM_EYE_INNER_L + s], lm->at[FM__LM_EYE_OUTER_L + s], eye[s]);
    }
    double origin[3], mouth[3], up0[3], d[3];
    midpoint(eye[0], eye[1], origin);
    midpoint(lm->at[FM__LM_MOUTH_CORNER_L], lm->at[FM__LM_MOUTH_CORNER_R], mouth);
    for (int i = 0; i < 3; i++)
        d[i] = eye[0][i] - eye[1][i];
    double scale = length(d);
    if (!(scale > 0.0) || !isfinite(scale))
        return fm__fail(err, FM_ERR_RANGE, "%s: the two eyes are at one point", fn);
    for (int i = 0; i < 3; i++)
        d[i] = origin[i] - mouth[i];
    if (!orthogonal_unit(d, left, up0))
        return fm__fail(err, FM_ERR_RANGE,
                        "%s: the mouth corners are level with the eyes: no up direction", fn);
    double height = dot(d, up0) / scale;
    if (!(height > 0.3 && height < 3.0))
        return fm__fail(err, FM_ERR_RANGE,
                        "%s: the mouth is %.3g eye distances below the eyes (a face has 0.3 to "
                        "3): check the mouth and eye landmarks",
                        fn, height);
    double forward0[3] = {left[1] * up0[2] - left[2] * up0[1], left[2] * up0[0] - left[0] * up0[2],
                          left[0] * up0[1] - left[1] * up0[0]};
    double nose[3];
    for (int i = 0; i < 3; i++)
        nose[i] = lm->at[FM__LM_NOSE_TIP][i] - origin[i];
    if (!(dot(nose, forward0) > 0.0))
        return fm__fail(err, FM_ERR_RANGE,
                        "%s: the nose tip points into the head: are the _l and _r landmarks "
                        "swapped? (_l is the subject's own left)",
                        fn);
    const double c = cos(HEAD_TILT), s = sin(HEAD_TILT);
    for (int i = 0; i < 3; i++) {
        frame->axis[0][i] = left[i];
        frame->axis[1][i] = c * up0[i] + s * forward0[i];
        frame->axis[2][i] = c * forward0[i] - s * up0[i];
    }
    frame->scale = scale;
    memcpy(frame->origin, origin, sizeof origin);

    /* The optional landmarks, now that the frame gives directions and the unit. */
    if (!have_centres) {
        const double ahead[3] = {0.0, 0.0, EYE_CENTRE_FORWARD};
        for (int k = 0; k < 2; k++)
            if (!lm->given[FM__LM_EYE_CENTRE_L + k])
                infer_point(lm, frame, FM__LM_EYE_CENTRE_L + k, eye[k], ahead, report);
        midpoint(lm->at[FM__LM_EYE_CENTRE_L], lm->at[FM__LM_EYE_CENTRE_R], frame->origin);
    }
    for (size_t k = 0; k < sizeof INFERRED / sizeof INFERRED[0]; k++) {
        const inferred_offset *o = &INFERRED[k];
        if (lm->given[o->id])
            continue;
        double off[3] = {o->offset[0], o->offset[1], o->offset[2]};
        if ((o->id - FM__LM_BROW_INNER_L) % 2 == 1) /* a right-side landmark */
            off[0] = -off[0];
        infer_point(lm, frame, o->id, lm->at[o->from], off, report);
    }
    if (!lm->given[FM__LM_NOSE_BRIDGE])
        infer_point(lm, frame, FM__LM_NOSE_BRIDGE, frame->origin, NOSE_BRIDGE_AT, report);
    if (!lm->given[FM__LM_FOREHEAD])
        infer_point(lm, frame, FM__LM_FOREHEAD, frame->origin, FOREHEAD_AT, report);
    fm__report_line(report,
                    "frame: origin (%.6g, %.6g, %.6g), left (%.4f, %.4f, %.4f), up (%.4f, %.4f, "
                    "%.4f), forward (%.4f, %.4f, %.4f), scale %.6g (the eye distance)",
                    frame->origin[0], frame->origin[1], frame->origin[2], frame->axis[0][0],
                    frame->axis[0][1], frame->axis[0][2], frame->axis[1][0], frame->axis[1][1],
                    frame->axis[1][2], frame->axis[2][0], frame->axis[2][1], frame->axis[2][2],
                    frame->scale);
    return FM_OK;
}
