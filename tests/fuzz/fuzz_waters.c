/* libFuzzer target for the geoface loaders, which read files: the input is written to temporary
 * files. Its first byte picks the loader; for the face, the rest is split at the first '@' into
 * faceline.dat and index.dat. Every input must load or fail with a message and no object. */
#define FM_EXPERIMENTAL /* the geoface loaders are experimental */
#include <facemuscle/facemuscle.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void put(const char *path, const uint8_t *data, size_t size)
{
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(data, 1, size, f) != size)
        abort();
    fclose(f);
}

static void check(fm_result r, const void *object, const fm_error *err)
{
    if ((r == FM_OK) != (object != NULL) || (r != FM_OK && err->message[0] == '\0'))
        abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0)
        return 0;
    char a[64], b[64];
    snprintf(a, sizeof a, "/tmp/fm-fuzz-%ld-a.dat", (long)getpid());
    snprintf(b, sizeof b, "/tmp/fm-fuzz-%ld-b.dat", (long)getpid());
    const uint8_t *body = data + 1;
    size_t n = size - 1;
    fm_error err;
    fm_mesh *mesh = NULL;
    switch (data[0] % 3) {
    case 0: {
        const uint8_t *at = memchr(body, '@', n);
        size_t first = at ? (size_t)(at - body) : n;
        put(a, body, first);
        put(b, at ? at + 1 : body, at ? n - first - 1 : 0);
        fm_result r = fm_waters_load_face(a, b, NULL, &mesh, &err);
        check(r, mesh, &err);
        break;
    }
    case 1: {
        /* Muscles need a mesh: a fixed triangle. */
        const float xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
        const uint32_t tri[] = {0, 1, 2};
        fm_mesh_desc d;
        fm_mesh_desc_default(&d);
        d.vertex_count = 3, d.positions = xyz, d.polygon_count = 1, d.indices = tri;
        d.index_count = sizeof tri / sizeof tri[0];
        if (fm_mesh_create(&d, &mesh, NULL) != FM_OK)
            abort();
        put(a, body, n);
        fm_muscles *muscles = NULL;
        fm_result r = fm_waters_load_muscles(mesh, a, NULL, &muscles, &err); /* sequential */
        check(r, muscles, &err);
        fm_muscles_destroy(muscles);
        break;
    }
    default: {
        put(a, body, n);
        fm_activation_table *table = NULL;
        enum { GEOFACE_MUSCLES = 18 };
        fm_result r = fm_waters_load_expressions(a, GEOFACE_MUSCLES, NULL, &table, &err);
        check(r, table, &err);
        fm_activation_table_destroy(table);
        break;
    }
    }
    fm_mesh_destroy(mesh);
    return 0;
}
