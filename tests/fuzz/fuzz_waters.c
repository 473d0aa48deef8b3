/* libFuzzer target for the geoface loaders. They take only paths (the header has no form from
 * memory), so the input goes into in-memory files (fuzz_file.h). Its first byte picks the
 * loader; for the face, the rest is split at the first '@' into faceline.dat and index.dat.
 * Every input must load or fail with a message and no object, also when an allocation fails
 * (fuzz_alloc.h). Build with -DFM_BUILD_FUZZERS=ON using clang, then run
 * build/tests/fuzz_waters [corpus folder]. */
#include "fuzz_file.h"

#define FM_EXPERIMENTAL /* the geoface loaders are experimental */
#include <facemuscle/facemuscle.h>

#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"

typedef struct input {
    int loader;
    const char *a, *b; /* the files' paths */
} input;

static void check(fm_result r, const void *object, const fm_error *err)
{
    if ((r == FM_OK) != (object != NULL) || err->code != r ||
        (r != FM_OK && (err->message[0] == '\0' || !fuzz_printable(err->message))))
        abort();
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    const input *in = user;
    (void)first;
    fm_waters_desc desc;
    fm_waters_desc_default(&desc);
    desc.allocator = a;
    fm_error err;
    fm_result r;
    if (in->loader == 0) {
        fm_mesh *mesh = NULL;
        r = fm_waters_load_face(in->a, in->b, &desc, &mesh, &err);
        check(r, mesh, &err);
        fm_mesh_destroy(mesh);
    } else if (in->loader == 1) {
        /* Muscles need a mesh: a fixed triangle, through the same allocator. */
        const float xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
        const uint32_t tri[] = {0, 1, 2};
        fm_mesh_desc d;
        fm_mesh_desc_default(&d);
        d.vertex_count = 3, d.positions = xyz, d.polygon_count = 1, d.indices = tri;
        d.index_count = sizeof tri / sizeof tri[0];
        d.allocator = a;
        fm_mesh *mesh = NULL;
        r = fm_mesh_create(&d, &mesh, &err);
        check(r, mesh, &err);
        if (r != FM_OK)
            return r;
        fm_muscles *muscles = NULL;
        r = fm_waters_load_muscles(mesh, in->a, &desc, &muscles, &err); /* sequential */
        check(r, muscles, &err);
        fm_muscles_destroy(muscles);
        fm_mesh_destroy(mesh);
    } else {
        fm_activation_table *table = NULL;
        enum { GEOFACE_MUSCLES = 18 };
        r = fm_waters_load_expressions(in->a, GEOFACE_MUSCLES, &desc, &table, &err);
        check(r, table, &err);
        fm_activation_table_destroy(table);
    }
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0)
        return 0;
    const uint8_t *body = data + 1;
    size_t n = size - 1;
    input in = {data[0] % 3, NULL, NULL};
    if (in.loader == 0) {
        const uint8_t *at = memchr(body, '@', n);
        size_t first = at ? (size_t)(at - body) : n;
        in.a = fuzz_file(0, body, first);
        in.b = fuzz_file(1, at ? at + 1 : body, at ? n - first - 1 : 0);
    } else {
        in.a = fuzz_file(0, body, n);
    }
    fuzz_twice(data, size, run, &in);
    return 0;
}
