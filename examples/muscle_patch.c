/* fm-patch: the muscle kinds on a patch of skin, written as OBJ frames.
 *
 * Builds a curved 41 x 41 grid (a cheek-like bump), puts one muscle of each displacement kind
 * and a rotation on it, and writes the rest pose and each muscle at full activation as OBJ
 * files, printing how far each muscle moved the skin.
 *
 * usage: fm-patch [output-folder]   (default: fm-patch-out) */
#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#define SIDE 41
#define COUNT (SIDE * SIDE)
#define MUSCLES 4

static fm_mesh *make_patch(void)
{
    static float xyz[COUNT * 3];
    static uint32_t quads[(SIDE - 1) * (SIDE - 1) * 4];
    for (int j = 0; j < SIDE; j++)
        for (int i = 0; i < SIDE; i++) {
            float x = (float)(i - SIDE / 2) * 0.1f, y = (float)(j - SIDE / 2) * 0.1f;
            float *p = xyz + 3 * (j * SIDE + i);
            p[0] = x;
            p[1] = y;
            p[2] = 0.6f * expf(-(x * x + y * y) / 2.0f); /* the bump */
        }
    uint32_t k = 0;
    for (uint32_t j = 0; j + 1 < SIDE; j++)
        for (uint32_t i = 0; i + 1 < SIDE; i++) {
            uint32_t a = j * SIDE + i;
            quads[k++] = a, quads[k++] = a + 1, quads[k++] = a + 1 + SIDE, quads[k++] = a + SIDE;
        }
    uint32_t sizes[(SIDE - 1) * (SIDE - 1)];
    for (uint32_t q = 0; q < (SIDE - 1) * (SIDE - 1); q++)
        sizes[q] = 4;
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = COUNT;
    d.positions = xyz;
    d.polygon_count = (SIDE - 1) * (SIDE - 1);
    d.polygon_sizes = sizes;
    d.indices = quads;
    d.index_count = k;
    fm_mesh *mesh = NULL;
    fm_error err;
    if (fm_mesh_create(&d, &mesh, &err) != FM_OK)
        fprintf(stderr, "fm-patch: %s\n", err.message);
    return mesh;
}

static void describe(fm_muscle_desc m[MUSCLES])
{
    fm_muscle_desc_default(&m[0], FM_MUSCLE_LINEAR); /* pulls the skin up and to the side */
    m[0].name = "linear";
    m[0].origin[0] = -0.5f, m[0].origin[2] = 0.5f;
    m[0].target[0] = -0.1f, m[0].target[1] = 0.6f, m[0].target[2] = 0.5f;
    m[0].radius = 1.2f;
    fm_muscle_desc_default(&m[1], FM_MUSCLE_SPHINCTER); /* squeezes in x, widens in y */
    m[1].name = "sphincter";
    m[1].origin[2] = 0.6f, m[1].target[2] = 0.6f;
    m[1].gain[0] = 0.8f, m[1].gain[1] = -0.3f, m[1].gain[2] = 0.0f;
    m[1].radius = 1.0f;
    fm_muscle_desc_default(&m[2], FM_MUSCLE_PINCH);
    m[2].name = "pinch";
    m[2].origin[0] = 1.0f, m[2].origin[1] = -1.0f;
    m[2].target[0] = 1.2f, m[2].target[1] = -1.2f, m[2].target[2] = 0.4f;
    m[2].radius = 0.8f;
    fm_muscle_desc_default(&m[3], FM_MUSCLE_ROTATION); /* the lower edge hinges about x */
    m[3].name = "hinge";
    m[3].origin[1] = -2.0f, m[3].radius = 1.5f;
    m[3].pivot[1] = -0.5f, m[3].pivot[2] = -1.0f;
    m[3].angle_per_unit = 0.35f;
}

int main(int argc, char **argv)
{
    const char *dir = argc > 1 ? argv[1] : "fm-patch-out";
    if (argc > 2 || (argc == 2 && argv[1][0] == '-')) {
        fprintf(stderr, "usage: fm-patch [output-folder]\n");
        return 2;
    }
    mkdir(dir, 0777); /* may exist already; fm_obj_save reports a real problem */
    fm_mesh *mesh = make_patch();
    if (!mesh)
        return 1;
    fm_muscle_desc m[MUSCLES];
    describe(m);
    fm_muscles_desc ld;
    fm_muscles_desc_default(&ld);
    ld.muscles = m;
    ld.muscle_count = MUSCLES;
    fm_muscles *layer = NULL;
    fm_error err;
    int status = 1;
    static float rest[COUNT * 3], posed[COUNT * 3];
    char path[1024];
    if (fm_muscles_create(mesh, &ld, &layer, &err) != FM_OK) {
        fprintf(stderr, "fm-patch: %s\n", err.message);
        goto done;
    }
    fm_mesh_get_positions(mesh, rest, 12);
    snprintf(path, sizeof path, "%s/rest.obj", dir);
    if (fm_obj_save(mesh, NULL, 12, path, &err) != FM_OK) {
        fprintf(stderr, "fm-patch: %s\n", err.message);
        goto done;
    }
    fm_mesh_info info = {.struct_size = sizeof info};
    fm_muscles_info layer_info = {.struct_size = sizeof layer_info};
    fm_mesh_get_info(mesh, &info);
    fm_muscles_get_info(layer, &layer_info);
    printf("fm-patch: libfacemuscle %s, %u vertices, %u muscles\n", fm_version_string(),
           (unsigned)info.vertex_count, (unsigned)layer_info.muscle_count);
    printf("wrote %s\n", path);
    printf("%-10s %9s %14s   %s\n", "muscle", "vertices", "max moved", "file");
    for (uint32_t i = 0; i < MUSCLES; i++) {
        float acts[MUSCLES] = {0};
        acts[i] = 1.0f;
        fm_muscles_evaluate(layer, acts, MUSCLES, posed, 12);
        float most = 0.0f;
        for (int v = 0; v < COUNT; v++) {
            float dx = posed[3 * v] - rest[3 * v], dy = posed[3 * v + 1] - rest[3 * v + 1];
            float dz = posed[3 * v + 2] - rest[3 * v + 2];
            float d = sqrtf(dx * dx + dy * dy + dz * dz);
            most = d > most ? d : most;
        }
        snprintf(path, sizeof path, "%s/%s.obj", dir, m[i].name);
        if (fm_obj_save(mesh, posed, 12, path, &err) != FM_OK) {
            fprintf(stderr, "fm-patch: %s\n", err.message);
            goto done;
        }
        fm_muscle_desc built = {.struct_size = sizeof built};
        uint32_t influence = 0; /* how many vertices the muscle can move */
        fm_muscles_get_muscle(layer, i, &built, &influence);
        printf("%-10s %9u %14.4f   %s\n", m[i].name, (unsigned)influence, (double)most, path);
    }
    status = 0;
done:
    fm_muscles_destroy(layer);
    fm_mesh_destroy(mesh);
    return status;
}
