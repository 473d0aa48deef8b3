#include "fm_test.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int fm_test_have_facedata(void)
{
    FILE *f = fopen(FM_FACEDATA_DIR "/README.md", "rb");
    if (!f)
        return 0;
    fclose(f);
    return 1;
}

const char *fm_test_facedata(int slot, const char *relative)
{
    static char buf[4][1024];
    snprintf(buf[slot & 3], sizeof buf[0], "%s/%s", FM_FACEDATA_DIR, relative);
    return buf[slot & 3];
}

static void *counting_alloc(void *user, size_t size, size_t alignment)
{
    fm_test_alloc *t = user;
    t->calls++;
    if (t->fail_at != 0 && t->calls == t->fail_at)
        return NULL;
    void *p = NULL;
    if (posix_memalign(&p, alignment < sizeof(void *) ? sizeof(void *) : alignment, size) != 0)
        return NULL;
    t->live_blocks++;
    t->live_bytes += (long long)size;
    return p;
}

static void counting_free(void *user, void *ptr, size_t size)
{
    fm_test_alloc *t = user;
    t->live_blocks--;
    t->live_bytes -= (long long)size;
    free(ptr);
}

void fm_test_alloc_init(fm_test_alloc *t, long fail_at)
{
    t->hooks.user = t;
    t->hooks.alloc = counting_alloc;
    t->hooks.free = counting_free;
    t->fail_at = fail_at;
    t->calls = 0;
    t->live_blocks = 0;
    t->live_bytes = 0;
}

fm_mesh *fm_test_grid(uint32_t n, float step)
{
    uint32_t side = n + 1, vc = side * side;
    float *pos = malloc(sizeof(float) * 3 * vc);
    uint32_t *idx = malloc(sizeof(uint32_t) * 6 * n * n);
    if (!pos || !idx) {
        free(pos);
        free(idx);
        return NULL;
    }
    for (uint32_t j = 0; j < side; j++)
        for (uint32_t i = 0; i < side; i++) {
            float *p = pos + 3 * (j * side + i);
            p[0] = ((float)i - (float)n / 2.0f) * step;
            p[1] = ((float)j - (float)n / 2.0f) * step;
            p[2] = 0.0f;
        }
    uint32_t k = 0;
    for (uint32_t j = 0; j < n; j++)
        for (uint32_t i = 0; i < n; i++) {
            uint32_t a = j * side + i, b = a + 1, c = a + side, d = c + 1;
            idx[k++] = a, idx[k++] = b, idx[k++] = d;
            idx[k++] = a, idx[k++] = d, idx[k++] = c;
        }
    fm_mesh_desc desc;
    fm_mesh_desc_default(&desc);
    desc.vertex_count = vc;
    desc.positions = pos;
    desc.polygon_count = 2 * n * n;
    desc.indices = idx;
    desc.index_count = k;
    fm_mesh *mesh = NULL;
    fm_mesh_create(&desc, &mesh, NULL);
    free(pos);
    free(idx);
    return mesh;
}

fm_mesh *fm_test_points(const float *xyz, uint32_t n)
{
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = n;
    d.positions = xyz;
    fm_mesh *m = NULL;
    assert_int_equal(fm_mesh_create(&d, &m, NULL), FM_OK);
    return m;
}

fm_muscles *fm_test_layer(const fm_mesh *mesh, const fm_muscle_desc *muscles, uint32_t n,
                          int32_t mode)
{
    fm_muscles_desc d;
    fm_muscles_desc_default(&d);
    d.mode = mode;
    d.muscles = muscles;
    d.muscle_count = n;
    fm_muscles *layer = NULL;
    fm_error err;
    fm_result r = fm_muscles_create(mesh, &d, &layer, &err);
    if (r != FM_OK)
        print_message("fm_muscles_create: %s\n", err.message);
    assert_int_equal(r, FM_OK);
    return layer;
}

uint32_t fm_test_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

float fm_test_float(uint32_t bits)
{
    float f;
    memcpy(&f, &bits, sizeof f);
    return f;
}
