/* The vertex groups the default muscles need, inferred from a face's landmarks and surface when
 * the mesh lacks them (fm_rig_create_from_landmarks). Every group is computed in the face's
 * frame (face_frame.h), in units of the eye distance, so the result follows the mesh through any
 * move, turn or scale. A group the mesh already has (by name) is never inferred, but the groups
 * derived from it are (skin_l from the mesh's skin). */
#ifndef FM_INFER_GROUPS_H
#define FM_INFER_GROUPS_H

#include "alloc.h"
#include "face_frame.h"
#include "mesh.h"
#include "rig_report.h"

/* The groups, in this order (those the mesh has are skipped):
 *  - skin: the connected parts of the surface that hold the mouth and eye corners;
 *  - eyeball_l/_r: other parts just behind an eye (never moved by the skin's muscles);
 *  - lips_upper, lips_lower: the lips, above and below the mouth line;
 *  - jaw: how much each vertex follows the jaw (1 on the lower lip and chin, fading out
 *    towards the mouth line's ends, the jaw angle and the neck; never on the upper lip);
 *  - maxilla: skin times (1 - jaw);
 *  - eyelid_upper_l/_r: the weights of the lid rotation (see fm__lid_fit); eyelid_lower_l/_r;
 *  - skin_but_lid_margins: the skin, fading to 0 on the lid margins and eye corners;
 *  - the sided masks <m>_l and <m>_r for m in skin, maxilla, jaw, skin_but_lid_margins: m
 *    times a smooth step across the mid-plane (0.5 on it), so that the left and right forms of
 *    a paired muscle add up to the mask on the midline;
 *  - lip_seal_upper, lip_seal_lower: only when the lips are apart at rest (see fm__lip_seal);
 *  - eyelid_fit_l/_r: only where one rotation cannot close an inferred lid (see fm__lid_fit);
 *  - jaw_bone: only for a mesh with its own teeth_lower or tongue group: the larger of jaw and
 *    those two, so that the jaw rotation turns the teeth and tongue with the chin. */

/* The rotation that closes one upper lid, for the eyelid_upper_<side> group: about the line
 * through `pivot` along `axis` (mesh coordinates; axis a unit vector), by `closure` radians at
 * weight 1 (the sign turns the lid down). valid is 0 when the mesh has no lid geometry there.
 *
 * Where the rotation leaves more than 5% of the rest gap on some upper margin vertex (the two
 * margins are not at one distance from any axis), the lid is refitted with a corrective and
 * `corrected` is 1: a linear muscle, added to the rotation at the same activation, and the
 * rotation (pivot, closure and margin weights replaced) together move each margin vertex onto
 * its lower partner: the vertex turns onto the point of its circle that the line back from its
 * partner along the pull meets, and the pull does the rest. The axis's centre (the fitted one
 * or an eyeball's radius behind the lid mids) and the pull direction are those that leave the
 * least gap. The muscle pulls from `fit_origin` (on the rotation's axis, so that turning a point
 * keeps its falloff) along `fit_pull`, with the cos^2 falloff of `fit_radius`, masked by the
 * group eyelid_fit_<side>, whose weights fade above the margin as the lid weights do. The mesh's
 * own eyelid_fit_<side> group, if any, is kept and used as the mask. */
typedef struct fm__lid_fit {
    int valid;
    double pivot[3], axis[3];
    double closure;
    double closed_gap; /* the first rotation's predicted gap at closure over the rest gap */
    int corrected;
    double fit_origin[3], fit_pull[3], fit_radius;
    double corrected_gap; /* predicted gap with the corrective, over the rest gap */
    /* The upper mid's partner on the lower margin: mid_partner_frac of the way from vertex
     * mid_partner[0] to [1]. A lid with a corrective is closed on it (their mids need not face
     * each other). */
    uint32_t mid_partner[2];
    double mid_partner_frac;
} fm__lid_fit;

/* Two linear muscles that close lips which are apart at rest: each moves its lip along its pull
 * (pull_lower = -pull_upper, along the mean gap between the lips), with the cos^2 falloff of
 * `radius` about `origin` (the mouth centre; mesh coordinates), masked by the group of its name,
 * whose weights make activation 1 move every point of the lip's slit contour half way to its
 * partner at the same lateral coordinate on the other lip along the pull, so the two meet but
 * for the gap's part across the pull (fading over the lip away from the slit). valid is 0 when the lips touch at rest (the widest gap between partners
 * is at most 2% of the eye distance) or the mouth has no slit; then no lip_seal group is
 * inferred. The mesh's own lip_seal_upper/_lower groups, if any, are kept (and used as masks). */
typedef struct fm__lip_seal {
    int valid;
    double origin[3], pull_upper[3], pull_lower[3], radius;
    double rest_gap; /* the widest gap between partners at rest, eye distances */
} fm__lip_seal;

typedef struct fm__group_list {
    fm_vertex_group_desc *groups; /* count groups, names and arrays inside block */
    uint32_t count;
    void *block;
    size_t block_size;
    fm__lid_fit lid[2]; /* left, right; valid 0 when the mesh has eyelid_upper_<side> already */
    fm__lip_seal seal;
} fm__group_list;

/* Infers the groups into *out (one allocation through a; free with fm__group_list_free) and
 * writes a line to the report per group inferred. fn names the public function for messages.
 * Returns FM_OK, FM_ERR_RANGE (the landmarks are not on one connected surface, or no vertex is
 * skin) or FM_ERR_OUT_OF_MEMORY; on failure *out is empty. */
fm_result fm__infer_groups(const fm_mesh *mesh, const fm__face_frame *frame,
                           const fm__face_landmarks *landmarks, const fm_allocator *a,
                           fm__group_list *out, fm__report *report, fm_error *err,
                           const char *fn);

void fm__group_list_free(const fm_allocator *a, fm__group_list *list);

#endif
