/* A program built against an installed libfacemuscle, as a user's would be: it must find the
 * header and library, the library it runs with must be the one its header describes, and the
 * ready face (the built-in face with its rig and expressions) must animate. */
#include <facemuscle/facemuscle.h>

#include <stdio.h>
#include <stdlib.h>

int main(void)
{
    if (fm_version_number() != FM_VERSION_NUMBER) {
        printf("header %s, library %s\n", FM_VERSION_STRING, fm_version_string());
        return 1;
    }
    fm_face *face = NULL;
    fm_face_info info = {.struct_size = sizeof info};
    float *xyz = NULL;
    fm_result r = fm_face_create(NULL, &face, NULL);
    if (r == FM_OK)
        r = fm_face_set_expression(face, "smile", 0.8f, NULL);
    if (r == FM_OK)
        r = fm_face_get_info(face, &info);
    if (r == FM_OK) {
        xyz = malloc((size_t)info.vertex_count * 3 * sizeof *xyz);
        r = xyz ? fm_face_evaluate(face, xyz, 3 * sizeof *xyz) : FM_ERR_OUT_OF_MEMORY;
    }
    free(xyz);
    fm_face_destroy(face);
    printf("libfacemuscle %s: a smiling face of %u vertices: %s\n", fm_version_string(),
           (unsigned)info.vertex_count, fm_result_string(r));
    return r == FM_OK ? 0 : 1;
}
