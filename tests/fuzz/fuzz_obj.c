/* libFuzzer target for the OBJ reader: any bytes must either load or fail with a message, and
 * whatever loads must write and read back to the same geometry. Every input is also read with
 * an allocation failing (fuzz_alloc.h). Build with -DFM_BUILD_FUZZERS=ON using clang, then run
 * build/tests/fuzz_obj [corpus folder]. */
#include <facemuscle/facemuscle.h>

#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"
#include "fuzz_buffer.h"

typedef struct input {
    const uint8_t *data;
    size_t size;
} input;

/* The mesh written as OBJ must read back to the same polygons and the same floats. */
static void check_round_trip(const fm_mesh *mesh)
{
    fm_mesh *again = NULL;
    fm_error err;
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
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    const input *in = user;
    fm_obj_read_desc desc;
    fm_obj_read_desc_default(&desc);
    desc.allocator = a;
    fm_mesh *mesh = NULL;
    fm_error err;
    fm_result r = fm_obj_parse((const char *)in->data, in->size, "fuzz.obj", &desc, &mesh, &err);
    if (r != FM_OK) {
        if (mesh || err.code != r || err.message[0] == '\0' || !fuzz_printable(err.message))
            abort(); /* a failure must return no mesh and say why */
        return r;
    }
    if (first)
        check_round_trip(mesh);
    fm_mesh_destroy(mesh);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    input in = {data, size};
    fuzz_twice(data, size, run, &in);
    return 0;
}
