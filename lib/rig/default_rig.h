/* The default rig's muscles and action units, placed on a mesh from its face frame and
 * landmarks (default_rig.c), and the path every rig from landmarks takes (landmark_rig.c). */
#ifndef FM_DEFAULT_RIG_H
#define FM_DEFAULT_RIG_H

#include "face_frame.h"
#include "infer_groups.h"

/* Room for any muscle, landmark or group name with its side: the longest,
 * "skin_but_lid_margins_l", has 22 characters. */
#define FM__NAME_SIZE 48

/* Places the default muscles on `mesh` (which must have every group they use: the sided masks
 * skin_l/_r, maxilla_l/_r, jaw_l/_r, skin_but_lid_margins_l/_r, and skin, jaw, eyelid_upper_l/_r
 * where the lids are to move) and builds the rig with the FACS action units. lid[s] is the lid
 * rotation fitted for the inferred eyelid_upper group of side s, or not valid when the group is
 * the mesh's own (then it is fitted from the landmarks here). When seal is valid (NULL: none),
 * the lip seal muscles lip_seal_upper/_lower are placed too (masked by the groups of those
 * names, each where the mesh has it) and driven by AU23 and AU24. Where lid[s] is corrected,
 * the linear muscle eyelid_fit_<side> is placed (masked by its group, where the mesh has it)
 * and driven with the lid rotation by AU7, AU43, AU45 and AU46 (not AU5). On success the rig
 * owns mesh. */
fm_result fm__default_rig_build(fm_mesh *mesh, const fm__face_frame *frame,
                                const fm__face_landmarks *landmarks, const fm__lid_fit lid[2],
                                const fm__lip_seal *seal, int32_t mode,
                                const fm_allocator *allocator, fm_rig **out, fm_error *err,
                                const char *fn);

/* fm_rig_create_from_landmarks with its descriptor read and checked (d): landmarks merged, frame
 * found, groups inferred into a copy of the mesh, muscles placed, the report kept by the rig.
 * `mesh` stays the caller's. */
fm_result fm__rig_from_landmarks(const fm_mesh *mesh, const fm_landmark_rig_desc *d, fm_rig **out,
                                 fm_error *err, const char *fn);

#endif
