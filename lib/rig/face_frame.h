/* The face's own frame and landmarks, from which the default muscles are placed on any mesh:
 * origin between the eye centres, unit axes towards the subject's left, up the face and out of
 * it, and the eye distance as the unit of length. Placement works in frame coordinates
 * q = (l, u, f) and maps back with fm__frame_world, so a mesh moved, turned or scaled gets the
 * same rig moved, turned or scaled. */
#ifndef FM_FACE_FRAME_H
#define FM_FACE_FRAME_H

#include <stdint.h>

#include "landmark_file.h"
#include "mesh.h"
#include "rig_report.h"

/* The landmarks the placement knows; _L is the subject's left. */
typedef enum fm__landmark_id {
    FM__LM_MOUTH_CORNER_L,
    FM__LM_MOUTH_CORNER_R,
    FM__LM_LIP_UPPER_MID,
    FM__LM_LIP_LOWER_MID,
    FM__LM_NOSE_TIP,
    FM__LM_CHIN,
    FM__LM_EYE_INNER_L,
    FM__LM_EYE_INNER_R,
    FM__LM_EYE_OUTER_L,
    FM__LM_EYE_OUTER_R,
    FM__LM_EYELID_UPPER_MID_L,
    FM__LM_EYELID_UPPER_MID_R,
    FM__LM_EYELID_LOWER_MID_L,
    FM__LM_EYELID_LOWER_MID_R,
    FM__LM_EYE_CENTRE_L, /* from here on: inferred when missing */
    FM__LM_EYE_CENTRE_R,
    FM__LM_BROW_INNER_L,
    FM__LM_BROW_INNER_R,
    FM__LM_BROW_OUTER_L,
    FM__LM_BROW_OUTER_R,
    FM__LM_NOSE_BRIDGE,
    FM__LM_FOREHEAD,
    FM__LM_COUNT
} fm__landmark_id;

#define FM__LM_FIRST_OPTIONAL FM__LM_EYE_CENTRE_L

/* The name of a landmark ("mouth_corner_l"). */
const char *fm__landmark_name(fm__landmark_id id);

typedef struct fm__face_landmarks {
    double at[FM__LM_COUNT][3];    /* rest positions, mesh coordinates */
    uint32_t vertex[FM__LM_COUNT]; /* the vertex, or UINT32_MAX for an inferred point */
    uint8_t given[FM__LM_COUNT];   /* 1: from the mesh or the caller; 0: inferred */
} fm__face_landmarks;

typedef struct fm__face_frame {
    double origin[3];
    double axis[3][3]; /* left, up, forward: orthonormal, forward = left x up */
    double scale;      /* the eye distance, > 0 */
} fm__face_frame;

/* Frame coordinates of the point p: (p - origin) . axis[k] / scale. */
static inline void fm__frame_local(const fm__face_frame *f, const double p[3], double q[3])
{
    double d[3] = {p[0] - f->origin[0], p[1] - f->origin[1], p[2] - f->origin[2]};
    for (int k = 0; k < 3; k++)
        q[k] = (d[0] * f->axis[k][0] + d[1] * f->axis[k][1] + d[2] * f->axis[k][2]) / f->scale;
}

/* The point of frame coordinates q: origin + scale (q0 left + q1 up + q2 forward). */
static inline void fm__frame_world(const fm__face_frame *f, const double q[3], double p[3])
{
    for (int i = 0; i < 3; i++)
        p[i] = f->origin[i] +
               f->scale * (q[0] * f->axis[0][i] + q[1] * f->axis[1][i] + q[2] * f->axis[2][i]);
}

/* The direction of frame components v (no origin, no scale). */
static inline void fm__frame_direction(const fm__face_frame *f, const double v[3], double out[3])
{
    for (int i = 0; i < 3; i++)
        out[i] = v[0] * f->axis[0][i] + v[1] * f->axis[1][i] + v[2] * f->axis[2][i];
}

/* The known landmarks from `list` (the merged landmarks of the mesh, a file and the caller)
 * into *out; a required one missing is FM_ERR_NOT_FOUND naming it. */
fm_result fm__face_landmarks_gather(const fm_mesh *mesh, const fm__landmark_list *list,
                                    fm__face_landmarks *out, fm__report *report, fm_error *err,
                                    const char *fn);

/* The frame of the landmarks, then the optional landmarks that are missing, inferred in it.
 * FM_ERR_RANGE for landmarks that cannot be a face (coincident, mouth not below the eyes,
 * mirrored), saying which. */
fm_result fm__face_frame_build(fm__face_landmarks *landmarks, fm__face_frame *frame,
                               fm__report *report, fm_error *err, const char *fn);

#endif
