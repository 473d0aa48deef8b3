/* Landmark tables of well-known mesh topologies, where a vertex id means the same point of the
 * face on every mesh of that topology. */
#include <string.h>

#include "mesh.h"

/* MediaPipe Face Mesh (canonical_face_model.obj; vertex index = landmark id). Checked on the
 * canonical mesh: +x is the subject's left, the lip and nose ids lie on the midline x = 0, the
 * lip mids are the inner contour's middle vertices (13 above 14) and each lid mid is the
 * margin vertex half way between the eye corners. */
#define FM_MEDIAPIPE_FACE                                                                          \
    {"mouth_corner_l", 291}, {"mouth_corner_r", 61}, {"lip_upper_mid", 13}, {"lip_lower_mid", 14}, \
        {"nose_tip", 1}, {"chin", 152}, {"eye_inner_l", 362}, {"eye_inner_r", 133},                \
        {"eye_outer_l", 263}, {"eye_outer_r", 33}, {"eyelid_upper_mid_l", 386},                    \
        {"eyelid_upper_mid_r", 159}, {"eyelid_lower_mid_l", 374}, {"eyelid_lower_mid_r", 145},     \
        {"brow_inner_l", 336}, {"brow_inner_r", 107}, {"brow_outer_l", 300}, {"brow_outer_r", 70}, \
        {"nose_bridge", 168},                                                                      \
    {                                                                                              \
        "forehead", 10                                                                             \
    }

static const fm_landmark_desc MEDIAPIPE_468[] = {FM_MEDIAPIPE_FACE};

/* The iris model appends 10 points: 468 is the right pupil's centre, 473 the left one's. */
static const fm_landmark_desc MEDIAPIPE_478[] = {
    FM_MEDIAPIPE_FACE, {"eye_centre_l", 473}, {"eye_centre_r", 468}};

typedef struct known_table {
    const char *topology;
    uint32_t vertex_count;
    const fm_landmark_desc *landmarks;
    uint32_t count;
} known_table;

static const known_table KNOWN[] = {
    {"mediapipe", 468, MEDIAPIPE_468, (uint32_t)(sizeof MEDIAPIPE_468 / sizeof MEDIAPIPE_468[0])},
    {"mediapipe", 478, MEDIAPIPE_478, (uint32_t)(sizeof MEDIAPIPE_478 / sizeof MEDIAPIPE_478[0])},
};

fm_result fm_known_landmarks(const char *topology, uint32_t vertex_count,
                             const fm_landmark_desc **out, uint32_t *out_count)
{
    if (out)
        *out = NULL;
    if (out_count)
        *out_count = 0;
    if (!topology || !out || !out_count)
        return FM_ERR_INVALID_ARG;
    for (size_t k = 0; k < sizeof KNOWN / sizeof KNOWN[0]; k++)
        if (strcmp(KNOWN[k].topology, topology) == 0 && KNOWN[k].vertex_count == vertex_count) {
            *out = KNOWN[k].landmarks;
            *out_count = KNOWN[k].count;
            return FM_OK;
        }
    return FM_ERR_NOT_FOUND;
}
