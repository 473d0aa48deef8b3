/* fm-geoface: Waters' geoface face and muscles, posed with each of its expressions.
 *
 * Reads faceline.dat, index.dat, muscle.dat and expression-macros.dat from a folder of geoface
 * data, applies every expression the way geoface does (muscles in file order, each on the
 * previous one's output) and writes one OBJ per expression.
 *
 * usage: fm-geoface <geoface-data-folder> [output-folder]   (default output: fm-geoface-out) */
/* The geoface loaders are in the header's experimental block: they may change in any release. */
#define FM_EXPERIMENTAL
#include <facemuscle/facemuscle.h>

#include <stdio.h>
#include <stdlib.h>
#include <sys/stat.h>

static const char *join(char *buf, size_t size, const char *dir, const char *name)
{
    snprintf(buf, size, "%s/%s", dir, name);
    return buf;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 3 || argv[1][0] == '-') {
        fprintf(stderr, "usage: fm-geoface <geoface-data-folder> [output-folder]\n");
        return 2;
    }
    const char *data = argv[1], *dir = argc > 2 ? argv[2] : "fm-geoface-out";
    char a[1024], b[1024];
    fm_error err;
    fm_mesh *mesh = NULL;
    fm_muscles *muscles = NULL;
    fm_activation_table *table = NULL;
    float *posed = NULL;
    int status = 1;

    /* NULL descriptors: the defaults, muscles applied in file order as geoface does. */
    fm_muscles_info layer = {.struct_size = sizeof layer};
    if (fm_waters_load_face(join(a, sizeof a, data, "faceline.dat"),
                            join(b, sizeof b, data, "index.dat"), NULL, &mesh, &err) != FM_OK ||
        fm_waters_load_muscles(mesh, join(a, sizeof a, data, "muscle.dat"), NULL, &muscles, &err) !=
            FM_OK ||
        fm_muscles_get_info(muscles, &layer) != FM_OK ||
        fm_waters_load_expressions(join(a, sizeof a, data, "expression-macros.dat"),
                                   layer.muscle_count, NULL, &table, &err) != FM_OK) {
        fprintf(stderr, "fm-geoface: %s\n", err.message);
        goto done;
    }
    fm_mesh_info info = {.struct_size = sizeof info};
    fm_activation_table_info rows = {.struct_size = sizeof rows};
    fm_mesh_get_info(mesh, &info);
    fm_activation_table_get_info(table, &rows);
    posed = malloc(sizeof(float) * 3 * info.vertex_count);
    if (!posed) {
        fprintf(stderr, "fm-geoface: out of memory\n");
        goto done;
    }
    mkdir(dir, 0777); /* may exist already; fm_obj_save reports a real problem */
    printf("fm-geoface: %u vertices, %u polygons, %u muscles, %u expressions\n",
           (unsigned)info.vertex_count, (unsigned)info.polygon_count, (unsigned)layer.muscle_count,
           (unsigned)rows.row_count);
    for (uint32_t r = 0; r < rows.row_count; r++) {
        const char *name;
        const float *values;
        fm_activation_table_get_row(table, r, &name, &values);
        fm_result res = fm_muscles_evaluate(muscles, values, rows.width, posed, 12);
        snprintf(a, sizeof a, "%s/%s.obj", dir, name);
        if (res == FM_OK)
            res = fm_obj_save(mesh, posed, 12, a, &err);
        else
            snprintf(err.message, sizeof err.message, "%s", fm_result_string(res));
        if (res != FM_OK) {
            fprintf(stderr, "fm-geoface: %s\n", err.message);
            goto done;
        }
        printf("wrote %s\n", a);
    }
    status = 0;
done:
    free(posed);
    fm_activation_table_destroy(table);
    fm_muscles_destroy(muscles);
    fm_mesh_destroy(mesh);
    return status;
}
