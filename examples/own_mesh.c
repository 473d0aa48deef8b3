/* Your own mesh for the examples (see own_mesh.h). */
#include "own_mesh.h"

#include <stdio.h>
#include <string.h>

int own_mesh_rig(const char *program, const char *mesh_path, const char *landmarks, fm_rig **rig,
                 fm_expressions **expressions, fm_phonemes **phonemes)
{
    fm_error err;
    fm_mesh *raw = NULL, *mesh = NULL;
    if (fm_obj_load(mesh_path, NULL, &raw, &err) != FM_OK) {
        fprintf(stderr, "%s: %s\n", program, err.message);
        return 1;
    }
    fm_mesh_info mi = {.struct_size = sizeof mi};
    fm_mesh_get_info(raw, &mi);
    fm_mesh_prepare_desc pd;
    fm_mesh_prepare_desc_default(&pd);
    if (strcmp(landmarks, "mediapipe") == 0) {
        if (fm_known_landmarks("mediapipe", mi.vertex_count, &pd.landmarks, &pd.landmark_count) !=
            FM_OK) {
            fprintf(stderr, "%s: %s has %u vertices; a MediaPipe Face Mesh has 468 or 478\n",
                    program, mesh_path, (unsigned)mi.vertex_count);
            fm_mesh_destroy(raw);
            return 1;
        }
    } else {
        pd.landmarks_path = landmarks;
    }
    fm_mesh_prepare_info pi = {.struct_size = sizeof pi};
    fm_result r = fm_mesh_prepare(raw, &pd, &mesh, &pi, &err);
    fm_mesh_destroy(raw);
    if (r == FM_OK) {
        printf("%s: removed %u polygons across the mouth and %u + %u across the eyes\n", mesh_path,
               (unsigned)pi.mouth_polygons_removed, (unsigned)pi.eye_polygons_removed[0],
               (unsigned)pi.eye_polygons_removed[1]);
        r = fm_rig_create_from_landmarks(mesh, NULL, rig, &err); /* the landmarks came along */
    }
    fm_mesh_destroy(mesh); /* the rig keeps its own copy */
    if (r == FM_OK)
        r = fm_expressions_create(*rig, NULL, expressions, &err);
    if (r == FM_OK && phonemes)
        r = fm_phonemes_create(*rig, NULL, phonemes, &err);
    if (r != FM_OK) {
        fprintf(stderr, "%s: %s\n", program, err.message);
        fm_expressions_destroy(*expressions);
        fm_rig_destroy(*rig);
        *rig = NULL;
        *expressions = NULL;
        return 1;
    }
    fm_rig_report report = {.struct_size = sizeof report};
    fm_rig_get_report(*rig, &report);
    printf("%s", report.text);
    return 0;
}

