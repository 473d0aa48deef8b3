// The public header must compile as C++ and link against the C library unchanged.
#include "facemuscle/facemuscle.h"

#include <cstdio>
#include <cstring>

int main()
{
    if (fm_version_number() != FM_VERSION_NUMBER ||
        std::strcmp(fm_version_string(), FM_VERSION_STRING) != 0) {
        std::printf("version mismatch: header %s, library %s\n", FM_VERSION_STRING,
                    fm_version_string());
        return 1;
    }
    const float positions[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t indices[] = {0, 1, 2};
    fm_mesh_desc desc;
    fm_mesh_desc_default(&desc);
    desc.vertex_count = 3;
    desc.positions = positions;
    desc.polygon_count = 1;
    desc.indices = indices;
    desc.index_count = 3;
    fm_mesh *mesh = nullptr;
    fm_error err;
    if (fm_mesh_create(&desc, &mesh, &err) != FM_OK) {
        std::printf("fm_mesh_create failed: %s\n", err.message);
        return 1;
    }
    fm_muscle_desc muscle;
    fm_muscle_desc_default(&muscle, FM_MUSCLE_LINEAR);
    muscle.name = "pull";
    muscle.target[1] = 1.0f;
    muscle.radius = 2.0f;
    fm_muscles_desc layer_desc;
    fm_muscles_desc_default(&layer_desc);
    layer_desc.muscles = &muscle;
    layer_desc.muscle_count = 1;
    fm_muscles *layer = nullptr;
    int status = 1;
    if (fm_muscles_create(mesh, &layer_desc, &layer, &err) == FM_OK) {
        float out[9];
        const float activation = 1.0f;
        // Vertex 0 sits at Po: it moves by the whole of Pd - Po = (0, 1, 0).
        if (fm_muscles_evaluate(layer, &activation, 1, out, 12) == FM_OK && out[1] == 1.0f)
            status = 0;
        else
            std::printf("unexpected evaluation result\n");
    } else {
        std::printf("fm_muscles_create failed: %s\n", err.message);
    }
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
    return status;
}
