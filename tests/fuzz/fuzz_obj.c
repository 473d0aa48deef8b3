/* libFuzzer target for the OBJ reader: any bytes must either load or fail with a message, and
 * whatever loads must write and read back to the same geometry. Build with
 * -DFM_BUILD_FUZZERS=ON using clang, then run build/tests/fuzz/fuzz_obj [corpus folder]. */
#include <facemuscle/facemuscle.h>

#include <stdlib.h>
#include <string.h>

#include "fuzz_buffer.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fm_mesh *mesh = NULL, *again = NULL;
    fm_error err;
    if (fm_obj_parse((const char *)data, size, "fuzz.obj", NULL, &mesh, &err) != FM_OK) {
        if (mesh || err.message[0] == '\0')
            abort(); /* a failure must return no mesh and say why */
        return 0;
    }
    buffer out = {NULL, 0, 0};
    if (fm_obj_write(mesh, NULL, 12, append, &out, &err) != FM_OK ||
        fm_obj_parse(out.data, out.size, "again.obj", NULL, &again, &err) != FM_OK)
        abort();
    fm_mesh_info info, info_again;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    info_again = info;
    if (fm_mesh_get_info(mesh, &info) != FM_OK || fm_mesh_get_info(again, &info_again) != FM_OK)
        abort();
    uint32_t n = info.vertex_count;
    if (info_again.vertex_count != n || info_again.index_count != info.index_count ||
        memcmp(info_again.indices, info.indices, sizeof(uint32_t) * info.index_count) != 0)
        abort();
    float *a = malloc(sizeof(float) * 3 * n), *b = malloc(sizeof(float) * 3 * n);
    if (a && b) {
        fm_mesh_get_positions(mesh, a, 12);
        fm_mesh_get_positions(again, b, 12);
        if (memcmp(a, b, sizeof(float) * 3 * n) != 0)
            abort();
    }
    free(a);
    free(b);
    free(out.data);
    fm_mesh_destroy(again);
    fm_mesh_destroy(mesh);
    return 0;
}
