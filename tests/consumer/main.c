/* A program built against an installed libfacemuscle, as a user's would be: it must find the
 * header and library, and the library it runs with must be the one its header describes. */
#include <facemuscle/facemuscle.h>

#include <stdio.h>

int main(void)
{
    if (fm_version_number() != FM_VERSION_NUMBER) {
        printf("header %s, library %s\n", FM_VERSION_STRING, fm_version_string());
        return 1;
    }
    fm_mesh *mesh = NULL;
    const float xyz[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const uint32_t tri[3] = {0, 1, 2};
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    d.vertex_count = 3, d.positions = xyz, d.polygon_count = 1, d.indices = tri, d.index_count = 3;
    fm_result r = fm_mesh_create(&d, &mesh, NULL);
    fm_mesh_destroy(mesh);
    printf("libfacemuscle %s: %s\n", fm_version_string(), fm_result_string(r));
    return r == FM_OK ? 0 : 1;
}
