/* fm-geoface: Waters' geoface face and muscles, posed with each of its expressions.
 *
 * Reads faceline.dat, index.dat, muscle.dat and expression-macros.dat from a folder of geoface
 * data, applies every expression the way geoface does (muscles in file order, each on the
 * previous one's output) and writes one OBJ per expression.
 *
 * usage: fm-geoface <geoface-data-folder> [output-folder]   (default output: fm-geoface-out) */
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

    if (fm_waters_load_face(join(a, sizeof a, data, "faceline.dat"),
                            join(b, sizeof b, data, "index.dat"), NULL, &mesh, &err) != FM_OK ||
        fm_waters_load_muscles(mesh, join(a, sizeof a, data, "muscle.dat"), FM_COMBINE_SEQUENTIAL,
                               NULL, &muscles, &err) != FM_OK ||
        fm_waters_load_expressions(join(a, sizeof a, data, "expression-macros.dat"),
                                   fm_muscles_count(muscles), NULL, &table, &err) != FM_OK) {
        fprintf(stderr, "fm-geoface: %s\n", err.message);
        goto done;
    }
    posed = malloc(sizeof(float) * 3 * fm_mesh_vertex_count(mesh));
    if (!posed) {
        fprintf(stderr, "fm-geoface: out of memory\n");
        goto done;
    }
    mkdir(dir, 0777); /* may exist already; fm_obj_save reports a real problem */
    printf("fm-geoface: %u vertices, %u polygons, %u muscles, %u expressions\n",
           (unsigned)fm_mesh_vertex_count(mesh), (unsigned)fm_mesh_polygon_count(mesh),
           (unsigned)fm_muscles_count(muscles), (unsigned)fm_activation_table_count(table));
    for (uint32_t r = 0; r < fm_activation_table_count(table); r++) {
        fm_result res = fm_muscles_evaluate(muscles, fm_activation_table_row(table, r),
                                            fm_activation_table_width(table), posed, 12);
        snprintf(a, sizeof a, "%s/%s.obj", dir, fm_activation_table_name(table, r));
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
