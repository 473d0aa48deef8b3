/* The rig's private layout, shared with the expression layer and the face instance. */
#ifndef FM_RIG_H
#define FM_RIG_H

#include "alloc.h"

/* The report of a rig from landmarks (fm_rig_get_report), one allocation. */
typedef struct fm__rig_report_block {
    size_t size;
    fm_rig_report numbers; /* numbers.text points at text */
    char text[];
} fm__rig_report_block;

typedef struct fm__action_unit {
    char *name;
    char *description; /* "" when none was given */
    uint32_t number;
    int32_t side;
    uint32_t channel_count;
    uint32_t *muscles;         /* indices into the layer */
    const char **muscle_names; /* the layer's own copies, for fm_rig_get_action_unit */
    float *weights;
} fm__action_unit;

struct fm_rig {
    fm_allocator allocator;
    size_t block_size;
    const fm_muscles *muscles;
    const fm_mesh *mesh;       /* the layer's */
    uint32_t muscle_count;     /* the layer's, kept for fm_rig_get_info */
    uint32_t vertex_count;     /* the mesh's */
    fm_muscles *owned_muscles; /* the default rig owns its layer and mesh */
    fm_mesh *owned_mesh;
    uint32_t action_unit_count;
    fm__action_unit *action_units;
    /* Per muscle of the layer, the vertices whose normal it can change (those of every polygon
     * with a corner it can move), ascending: muscle i's are
     * normal_vertices[normal_first[i] .. normal_first[i + 1]) (muscle_count + 1 offsets). */
    uint32_t *normal_first;
    uint32_t *normal_vertices;
    fm__rig_report_block *report; /* NULL but for rigs from landmarks */
};

/* Builds the rig; on success it takes ownership of owned_mesh and owned_muscles (which may be
 * NULL), on failure the caller keeps them. fn names the function the caller called, in
 * messages ("fm_rig_create"). */
fm_result fm__rig_create(const fm_rig_desc *desc, fm_mesh *owned_mesh, fm_muscles *owned_muscles,
                         fm_rig **out, fm_error *err, const char *fn);

/* fm_rig_create_default, with messages naming fn instead (a face that builds its own rig
 * passes "fm_face_create"). */
fm_result fm__rig_create_default(const fm_default_rig_desc *desc, fm_rig **out, fm_error *err,
                                 const char *fn);

/* Looks up `count` action unit names of the rig into units[] and checks their values: each
 * found, none twice, finite and in [0, 1]. On failure the message reads "where: ...".
 * Shared by expressions and visemes, which are both weighted sets of action units. */
fm_result fm__rig_resolve_units(const fm_rig *rig, const char *const *names, const float *values,
                                uint32_t count, uint32_t *units, const char *where, fm_error *err);

#endif
