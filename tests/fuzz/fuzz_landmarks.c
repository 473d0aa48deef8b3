/* libFuzzer target for landmarks files ({"landmarks": {"name": vertex, ...}}), read through
 * fm_mesh_prepare's landmarks_path over the built-in face: the loader takes only a path, so
 * the input goes into an in-memory file (fuzz_file.h). Any bytes must either prepare a mesh
 * whose landmarks all lie on it, or fail with a message naming fm_mesh_prepare and no mesh,
 * also when an allocation fails (fuzz_alloc.h). Build with -DFM_BUILD_FUZZERS=ON using clang,
 * then run build/tests/fuzz_landmarks [corpus folder]. */
#include "fuzz_file.h"

#include <facemuscle/facemuscle.h>

#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"

static fm_mesh *face; /* the built-in face at its lowest detail, made once */

typedef struct input {
    const char *path;
} input;

static void check_prepared(const fm_mesh *out)
{
    fm_mesh_info in_info = {.struct_size = sizeof in_info}, info = {.struct_size = sizeof info};
    if (fm_mesh_get_info(face, &in_info) != FM_OK || fm_mesh_get_info(out, &info) != FM_OK ||
        info.vertex_count < in_info.vertex_count)
        abort();
    for (uint32_t k = 0; k < info.landmark_count; k++) {
        fm_landmark_desc l;
        uint32_t v;
        if (fm_mesh_get_landmark(out, k, &l) != FM_OK || l.vertex >= info.vertex_count ||
            fm_mesh_find_landmark(out, l.name, &v) != FM_OK || v != l.vertex)
            abort();
    }
    if (info.vertex_source)
        for (uint32_t v = 0; v < info.vertex_count; v++)
            if (info.vertex_source[v] >= in_info.vertex_count ||
                (v < in_info.vertex_count && info.vertex_source[v] != v))
                abort();
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    const input *in = user;
    fm_mesh_prepare_desc desc;
    fm_mesh_prepare_desc_default(&desc);
    desc.landmarks_path = in->path;
    desc.allocator = a;
    fm_mesh *out = NULL;
    fm_mesh_prepare_info info = {.struct_size = sizeof info};
    fm_error err;
    fm_result r = fm_mesh_prepare(face, &desc, &out, &info, &err);
    if (r != FM_OK) {
        if (out || err.code != r || strncmp(err.message, "fm_mesh_prepare", 15) != 0 ||
            !fuzz_printable(err.message))
            abort();
        return r;
    }
    if (first)
        check_prepared(out);
    fm_mesh_destroy(out);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!face) {
        fm_builtin_face_desc d;
        fm_builtin_face_desc_default(&d);
        d.detail = 1;
        if (fm_builtin_face_create(&d, &face, NULL) != FM_OK)
            abort();
    }
    input in = {fuzz_file(0, data, size)};
    fuzz_twice(data, size, run, &in);
    return 0;
}
