/* Mesh: validated copy of the caller's geometry, vertex groups and landmarks. */
#include "mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "names.h"

void fm_mesh_desc_default(fm_mesh_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
    desc->position_stride = 12;
}

int fm__polygon_is_degenerate(const uint32_t *indices, uint32_t n)
{
    if (n < 3)
        return 1;
    uint32_t a = indices[0], k = 1;
    while (k < n && indices[k] == a)
        k++;
    if (k == n)
        return 1;
    uint32_t b = indices[k];
    for (; k < n; k++)
        if (indices[k] != a && indices[k] != b)
            return 0;
    return 1;
}

static uint32_t corners_of(const fm_mesh_desc *d, uint32_t p)
{
    return d->polygon_sizes ? d->polygon_sizes[p] : 3u;
}

static fm_result check_geometry(const fm_mesh_desc *d, fm_error *err)
{
    if (d->vertex_count == 0)
        return fm__fail(err, FM_ERR_NO_VERTICES, "fm_mesh_create: the mesh has no vertices");
    if (d->vertex_count > UINT32_MAX - FM_PAD_FLOATS)
        return fm__fail(err, FM_ERR_TOO_LARGE, "fm_mesh_create: %u vertices is too many",
                        (unsigned)d->vertex_count);
    if (!d->positions)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_mesh_create: positions is NULL");
    if (fm__check_stride(d->position_stride) != FM_OK)
        return fm__fail(err, FM_ERR_BAD_STRIDE,
                        "fm_mesh_create: position_stride must be >= 12 and a multiple of 4 "
                        "(got %u)",
                        (unsigned)d->position_stride);
    for (uint32_t i = 0; i < d->vertex_count; i++) {
        const float *p = fm__at(d->positions, d->position_stride, i);
        for (int c = 0; c < 3; c++)
            if (!isfinite(p[c]))
                return fm__fail(err, FM_ERR_NOT_FINITE,
                                "fm_mesh_create: vertex %u has a non-finite coordinate %c",
                                (unsigned)i, "xyz"[c]);
    }

    uint64_t corners = 0;
    for (uint32_t p = 0; p < d->polygon_count; p++) {
        uint32_t n = corners_of(d, p);
        if (n < 3)
            return fm__fail(err, FM_ERR_DEGENERATE,
                            "fm_mesh_create: polygon %u has %u corners, expected at least 3",
                            (unsigned)p, (unsigned)n);
        corners += n;
    }
    if (corners != d->index_count)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "fm_mesh_create: the polygons have %llu corners but index_count is %u",
                        (unsigned long long)corners, (unsigned)d->index_count);
    if (d->index_count > 0 && !d->indices)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_mesh_create: indices is NULL");

    uint32_t first = 0;
    for (uint32_t p = 0; p < d->polygon_count; p++) {
        uint32_t n = corners_of(d, p);
        for (uint32_t k = 0; k < n; k++)
            if (d->indices[first + k] >= d->vertex_count)
                return fm__fail(err, FM_ERR_INDEX_RANGE,
                                "fm_mesh_create: polygon %u corner %u is vertex %u, but the mesh "
                                "has %u vertices",
                                (unsigned)p, (unsigned)k, (unsigned)d->indices[first + k],
                                (unsigned)d->vertex_count);
        if (fm__polygon_is_degenerate(d->indices + first, n))
            return fm__fail(err, FM_ERR_DEGENERATE,
                            "fm_mesh_create: polygon %u has fewer than 3 distinct vertices",
                            (unsigned)p);
        first += n;
    }
    if (d->corner_uvs)
        for (size_t i = 0; i < 2 * (size_t)d->index_count; i++)
            if (!isfinite(d->corner_uvs[i]))
                return fm__fail(err, FM_ERR_NOT_FINITE,
                                "fm_mesh_create: corner %u has a non-finite uv", (unsigned)(i / 2));
    return FM_OK;
}

static int name_ok(const char *name) { return name && name[0] != '\0'; }

static fm_result check_groups(const fm_mesh_desc *d, fm_error *err)
{
    if (d->group_count > 0 && !d->groups)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_mesh_create: groups is NULL");
    for (uint32_t g = 0; g < d->group_count; g++) {
        const fm_vertex_group_desc *gd = &d->groups[g];
        if (!name_ok(gd->name))
            return fm__fail(err, FM_ERR_INVALID_ARG, "fm_mesh_create: groups[%u] has no name",
                            (unsigned)g);
        if (gd->count > 0 && !gd->vertices)
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "fm_mesh_create: group '%s' has %u vertices but vertices is NULL",
                            gd->name, (unsigned)gd->count);
        for (uint32_t k = 0; k < gd->count; k++) {
            if (gd->vertices[k] >= d->vertex_count)
                return fm__fail(err, FM_ERR_INDEX_RANGE,
                                "fm_mesh_create: group '%s' lists vertex %u, but the mesh has %u "
                                "vertices",
                                gd->name, (unsigned)gd->vertices[k], (unsigned)d->vertex_count);
            if (gd->weights && !isfinite(gd->weights[k]))
                return fm__fail(err, FM_ERR_NOT_FINITE,
                                "fm_mesh_create: group '%s' weight %u is not finite", gd->name,
                                (unsigned)k);
            if (gd->weights && (gd->weights[k] < 0.0f || gd->weights[k] > 1.0f))
                return fm__fail(err, FM_ERR_RANGE,
                                "fm_mesh_create: group '%s' weight %u must be in [0, 1] (got %g)",
                                gd->name, (unsigned)k, (double)gd->weights[k]);
        }
    }
    if (d->landmark_count > 0 && !d->landmarks)
        return fm__fail(err, FM_ERR_INVALID_ARG, "fm_mesh_create: landmarks is NULL");
    for (uint32_t l = 0; l < d->landmark_count; l++) {
        const fm_landmark_desc *ld = &d->landmarks[l];
        if (!name_ok(ld->name))
            return fm__fail(err, FM_ERR_INVALID_ARG, "fm_mesh_create: landmarks[%u] has no name",
                            (unsigned)l);
        if (ld->vertex >= d->vertex_count)
            return fm__fail(err, FM_ERR_INDEX_RANGE,
                            "fm_mesh_create: landmark '%s' is vertex %u, but the mesh has %u "
                            "vertices",
                            ld->name, (unsigned)ld->vertex, (unsigned)d->vertex_count);
    }
    return FM_OK;
}

/* Group names must differ, and so must landmark names. */
static fm_result check_unique_names(const fm_allocator *a, const fm_mesh_desc *d, fm_error *err)
{
    uint32_t n = d->group_count > d->landmark_count ? d->group_count : d->landmark_count;
    if (n < 2)
        return FM_OK;
    size_t size = (size_t)n * sizeof(fm__name_ref);
    fm__name_ref *refs = fm__alloc(a, size);
    if (!refs)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_mesh_create: out of memory");
    fm_result r = FM_OK;
    uint32_t first, second;
    for (uint32_t g = 0; g < d->group_count; g++)
        refs[g] = (fm__name_ref){d->groups[g].name, g};
    if (fm__sort_names(refs, d->group_count, &first, &second))
        r = fm__fail(err, FM_ERR_DUPLICATE_NAME,
                     "fm_mesh_create: groups[%u] and groups[%u] are both named '%s'",
                     (unsigned)first, (unsigned)second, d->groups[first].name);
    for (uint32_t l = 0; l < d->landmark_count && r == FM_OK; l++)
        refs[l] = (fm__name_ref){d->landmarks[l].name, l};
    if (r == FM_OK && fm__sort_names(refs, d->landmark_count, &first, &second))
        r = fm__fail(err, FM_ERR_DUPLICATE_NAME,
                     "fm_mesh_create: landmarks[%u] and landmarks[%u] are both named '%s'",
                     (unsigned)first, (unsigned)second, d->landmarks[first].name);
    fm__free(a, refs, size);
    return r;
}

/* Offsets of every array in the mesh's single block. */
typedef struct mesh_layout {
    fm__layout l;
    size_t x, y, z, polygon_first, indices, uvs, groups, landmarks;
    size_t *group_vertices, *group_weights, *group_names, *landmark_names;
} mesh_layout;

typedef struct vertex_weight {
    uint32_t vertex;
    float weight;
} vertex_weight;

static int by_vertex(const void *a, const void *b)
{
    uint32_t va = ((const vertex_weight *)a)->vertex, vb = ((const vertex_weight *)b)->vertex;
    return (va > vb) - (va < vb);
}

/* Copies group g into the mesh, sorted by vertex, via the scratch array. Fails on a vertex
 * listed twice. */
static fm_result copy_group(fm_mesh *m, const fm_vertex_group_desc *gd, vertex_weight *scratch,
                            fm_error *err)
{
    fm__group *g = &m->groups[m->group_count];
    for (uint32_t k = 0; k < gd->count; k++) {
        scratch[k].vertex = gd->vertices[k];
        scratch[k].weight = gd->weights ? gd->weights[k] : 1.0f;
    }
    if (gd->count > 1)
        qsort(scratch, gd->count, sizeof *scratch, by_vertex);
    for (uint32_t k = 0; k < gd->count; k++) {
        if (k > 0 && scratch[k].vertex == scratch[k - 1].vertex)
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            "fm_mesh_create: group '%s' lists vertex %u twice", gd->name,
                            (unsigned)scratch[k].vertex);
        g->vertices[k] = scratch[k].vertex;
        g->weights[k] = scratch[k].weight;
    }
    g->count = gd->count;
    strcpy(g->name, gd->name);
    m->group_count++;
    return FM_OK;
}

static void copy_geometry(fm_mesh *m, const fm_mesh_desc *d)
{
    for (uint32_t i = 0; i < m->padded_count; i++) {
        if (i < d->vertex_count) {
            const float *p = fm__at(d->positions, d->position_stride, i);
            m->x[i] = p[0];
            m->y[i] = p[1];
            m->z[i] = p[2];
            for (int c = 0; c < 3; c++) {
                if (i == 0 || p[c] < m->bounds_min[c])
                    m->bounds_min[c] = p[c];
                if (i == 0 || p[c] > m->bounds_max[c])
                    m->bounds_max[c] = p[c];
            }
        } else {
            m->x[i] = m->y[i] = m->z[i] = 0.0f;
        }
    }
    uint32_t first = 0;
    for (uint32_t p = 0; p < d->polygon_count; p++) {
        m->polygon_first[p] = first;
        first += corners_of(d, p);
    }
    m->polygon_first[d->polygon_count] = first;
    if (d->index_count)
        memcpy(m->indices, d->indices, (size_t)d->index_count * sizeof *m->indices);
    if (m->corner_uvs)
        memcpy(m->corner_uvs, d->corner_uvs, (size_t)d->index_count * 2 * sizeof(float));
}

fm_result fm_mesh_create(const fm_mesh_desc *desc, fm_mesh **out_mesh, fm_error *err)
{
    if (out_mesh)
        *out_mesh = NULL;
    fm_result checked = fm__check_desc(err, "fm_mesh_create", desc, desc ? desc->struct_size : 0,
                                       sizeof *desc, out_mesh, "out_mesh", "fm_mesh_desc_default");
    if (checked != FM_OK)
        return checked;
    fm_result r = check_geometry(desc, err);
    if (r == FM_OK)
        r = check_groups(desc, err);
    if (r != FM_OK)
        return r;

    fm_allocator a;
    fm__allocator_resolve(desc->allocator, &a);
    r = check_unique_names(&a, desc, err);
    if (r != FM_OK)
        return r;
    uint32_t padded = (desc->vertex_count + FM_PAD_FLOATS - 1) / FM_PAD_FLOATS * FM_PAD_FLOATS;

    /* Layout: the struct first, then every array. */
    fm__layout l = {0, 0};
    fm__layout_reserve(&l, 1, sizeof(fm_mesh));
    size_t ox = fm__layout_reserve(&l, padded, sizeof(float));
    size_t oy = fm__layout_reserve(&l, padded, sizeof(float));
    size_t oz = fm__layout_reserve(&l, padded, sizeof(float));
    size_t opf = fm__layout_reserve(&l, (size_t)desc->polygon_count + 1, sizeof(uint32_t));
    size_t oidx = fm__layout_reserve(&l, desc->index_count, sizeof(uint32_t));
    size_t ouv =
        fm__layout_reserve(&l, desc->corner_uvs ? (size_t)desc->index_count * 2 : 0, sizeof(float));
    size_t ogroups = fm__layout_reserve(&l, desc->group_count, sizeof(fm__group));
    size_t olandmarks = fm__layout_reserve(&l, desc->landmark_count, sizeof(fm__landmark));
    size_t ostrings = fm__layout_reserve(&l, 0, 1);
    size_t max_group = 0;
    /* Group arrays and names go after the fixed part, in order; their offsets are recomputed
     * in the same order while carving. */
    for (uint32_t g = 0; g < desc->group_count; g++) {
        fm__layout_reserve(&l, desc->groups[g].count, sizeof(uint32_t));
        fm__layout_reserve(&l, desc->groups[g].count, sizeof(float));
        fm__layout_reserve(&l, strlen(desc->groups[g].name) + 1, 1);
        if (desc->groups[g].count > max_group)
            max_group = desc->groups[g].count;
    }
    for (uint32_t k = 0; k < desc->landmark_count; k++)
        fm__layout_reserve(&l, strlen(desc->landmarks[k].name) + 1, 1);
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, "fm_mesh_create: the mesh is too large");

    size_t scratch_size = max_group * sizeof(vertex_weight);
    unsigned char *block = fm__alloc(&a, l.size);
    vertex_weight *scratch = max_group ? fm__alloc(&a, scratch_size) : NULL;
    if (!block || (max_group && !scratch)) {
        fm__free(&a, block, l.size);
        fm__free(&a, scratch, scratch_size);
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "fm_mesh_create: out of memory (%zu bytes)",
                        l.size);
    }

    fm_mesh *m = FM_CARVE(fm_mesh, block, 0);
    memset(m, 0, sizeof *m);
    m->allocator = a;
    m->block_size = l.size;
    m->vertex_count = desc->vertex_count;
    m->padded_count = padded;
    m->x = FM_CARVE(float, block, ox);
    m->y = FM_CARVE(float, block, oy);
    m->z = FM_CARVE(float, block, oz);
    m->polygon_count = desc->polygon_count;
    m->index_count = desc->index_count;
    m->polygon_first = FM_CARVE(uint32_t, block, opf);
    m->indices = FM_CARVE(uint32_t, block, oidx);
    m->corner_uvs = desc->corner_uvs && desc->index_count ? FM_CARVE(float, block, ouv) : NULL;
    m->groups = FM_CARVE(fm__group, block, ogroups);
    m->landmarks = FM_CARVE(fm__landmark, block, olandmarks);
    copy_geometry(m, desc);

    fm__layout carve = {ostrings, 0};
    r = FM_OK;
    for (uint32_t g = 0; g < desc->group_count && r == FM_OK; g++) {
        fm__group *grp = &m->groups[g];
        grp->vertices = FM_CARVE(
            uint32_t, block, fm__layout_reserve(&carve, desc->groups[g].count, sizeof(uint32_t)));
        grp->weights = FM_CARVE(float, block,
                                fm__layout_reserve(&carve, desc->groups[g].count, sizeof(float)));
        grp->name =
            FM_CARVE(char, block, fm__layout_reserve(&carve, strlen(desc->groups[g].name) + 1, 1));
        r = copy_group(m, &desc->groups[g], scratch, err);
    }
    for (uint32_t k = 0; k < desc->landmark_count && r == FM_OK; k++) {
        fm__landmark *lm = &m->landmarks[k];
        lm->name = FM_CARVE(char, block,
                            fm__layout_reserve(&carve, strlen(desc->landmarks[k].name) + 1, 1));
        strcpy(lm->name, desc->landmarks[k].name);
        lm->vertex = desc->landmarks[k].vertex;
        m->landmark_count++;
    }
    fm__free(&a, scratch, scratch_size);
    if (r != FM_OK) {
        fm__free(&a, block, l.size);
        return r;
    }
    *out_mesh = m;
    fm__ok(err);
    return FM_OK;
}

void fm_mesh_destroy(fm_mesh *mesh)
{
    if (!mesh)
        return;
    fm_allocator a = mesh->allocator;
    fm__free(&a, mesh, mesh->block_size);
}

uint32_t fm_mesh_vertex_count(const fm_mesh *mesh) { return mesh ? mesh->vertex_count : 0; }
uint32_t fm_mesh_polygon_count(const fm_mesh *mesh) { return mesh ? mesh->polygon_count : 0; }
uint32_t fm_mesh_index_count(const fm_mesh *mesh) { return mesh ? mesh->index_count : 0; }
uint32_t fm_mesh_group_count(const fm_mesh *mesh) { return mesh ? mesh->group_count : 0; }
uint32_t fm_mesh_landmark_count(const fm_mesh *mesh) { return mesh ? mesh->landmark_count : 0; }
int32_t fm_mesh_has_uvs(const fm_mesh *mesh) { return mesh && mesh->corner_uvs ? 1 : 0; }
const uint32_t *fm_mesh_indices(const fm_mesh *mesh) { return mesh ? mesh->indices : NULL; }
const float *fm_mesh_corner_uvs(const fm_mesh *mesh) { return mesh ? mesh->corner_uvs : NULL; }

fm_result fm_mesh_get_positions(const fm_mesh *mesh, float *out, uint32_t stride)
{
    if (!mesh || !out)
        return FM_ERR_INVALID_ARG;
    if (fm__check_stride(stride) != FM_OK)
        return FM_ERR_BAD_STRIDE;
    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        float *p = fm__at_mut(out, stride, i);
        p[0] = mesh->x[i];
        p[1] = mesh->y[i];
        p[2] = mesh->z[i];
    }
    return FM_OK;
}

fm_result fm_mesh_get_polygon(const fm_mesh *mesh, uint32_t polygon, uint32_t *out_first,
                              uint32_t *out_size)
{
    if (!mesh || !out_first || !out_size)
        return FM_ERR_INVALID_ARG;
    if (polygon >= mesh->polygon_count)
        return FM_ERR_INDEX_RANGE;
    *out_first = mesh->polygon_first[polygon];
    *out_size = mesh->polygon_first[polygon + 1] - mesh->polygon_first[polygon];
    return FM_OK;
}

fm_result fm_mesh_get_bounds(const fm_mesh *mesh, float out_min[3], float out_max[3])
{
    if (!mesh || !out_min || !out_max)
        return FM_ERR_INVALID_ARG;
    for (int c = 0; c < 3; c++) {
        out_min[c] = mesh->bounds_min[c];
        out_max[c] = mesh->bounds_max[c];
    }
    return FM_OK;
}

fm_result fm_mesh_compute_normals(const fm_mesh *mesh, const float *positions,
                                  uint32_t position_stride, float *out, uint32_t out_stride)
{
    if (!mesh || !out)
        return FM_ERR_INVALID_ARG;
    if (fm__check_stride(out_stride) != FM_OK ||
        (positions && fm__check_stride(position_stride) != FM_OK))
        return FM_ERR_BAD_STRIDE;

    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        float *n = fm__at_mut(out, out_stride, i);
        n[0] = n[1] = n[2] = 0.0f;
    }
    for (uint32_t p = 0; p < mesh->polygon_count; p++) {
        uint32_t first = mesh->polygon_first[p], count = mesh->polygon_first[p + 1] - first;
        const uint32_t *idx = mesh->indices + first;
        /* Newell's method: exact for planar polygons, a good average for warped ones. */
        float nx = 0.0f, ny = 0.0f, nz = 0.0f;
        for (uint32_t k = 0; k < count; k++) {
            uint32_t i = idx[k], j = idx[k + 1 == count ? 0 : k + 1];
            float xi, yi, zi, xj, yj, zj;
            if (positions) {
                const float *pi = fm__at(positions, position_stride, i);
                const float *pj = fm__at(positions, position_stride, j);
                xi = pi[0], yi = pi[1], zi = pi[2], xj = pj[0], yj = pj[1], zj = pj[2];
            } else {
                xi = mesh->x[i], yi = mesh->y[i], zi = mesh->z[i];
                xj = mesh->x[j], yj = mesh->y[j], zj = mesh->z[j];
            }
            nx += (yi - yj) * (zi + zj);
            ny += (zi - zj) * (xi + xj);
            nz += (xi - xj) * (yi + yj);
        }
        for (uint32_t k = 0; k < count; k++) {
            float *n = fm__at_mut(out, out_stride, idx[k]);
            n[0] += nx;
            n[1] += ny;
            n[2] += nz;
        }
    }
    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        float *n = fm__at_mut(out, out_stride, i);
        float len = sqrtf(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        if (len > 0.0f && isfinite(len)) {
            n[0] /= len;
            n[1] /= len;
            n[2] /= len;
        } else {
            n[0] = n[1] = n[2] = 0.0f;
        }
    }
    return FM_OK;
}

fm_result fm_mesh_find_group(const fm_mesh *mesh, const char *name, uint32_t *out_index)
{
    if (!mesh || !name || !out_index)
        return FM_ERR_INVALID_ARG;
    for (uint32_t g = 0; g < mesh->group_count; g++)
        if (strcmp(mesh->groups[g].name, name) == 0) {
            *out_index = g;
            return FM_OK;
        }
    return FM_ERR_NOT_FOUND;
}

const char *fm_mesh_group_name(const fm_mesh *mesh, uint32_t group)
{
    return mesh && group < mesh->group_count ? mesh->groups[group].name : NULL;
}

uint32_t fm_mesh_group_size(const fm_mesh *mesh, uint32_t group)
{
    return mesh && group < mesh->group_count ? mesh->groups[group].count : 0;
}

const uint32_t *fm_mesh_group_vertices(const fm_mesh *mesh, uint32_t group)
{
    return mesh && group < mesh->group_count ? mesh->groups[group].vertices : NULL;
}

const float *fm_mesh_group_weights(const fm_mesh *mesh, uint32_t group)
{
    return mesh && group < mesh->group_count ? mesh->groups[group].weights : NULL;
}

fm_result fm_mesh_find_landmark(const fm_mesh *mesh, const char *name, uint32_t *out_vertex)
{
    if (!mesh || !name || !out_vertex)
        return FM_ERR_INVALID_ARG;
    for (uint32_t k = 0; k < mesh->landmark_count; k++)
        if (strcmp(mesh->landmarks[k].name, name) == 0) {
            *out_vertex = mesh->landmarks[k].vertex;
            return FM_OK;
        }
    return FM_ERR_NOT_FOUND;
}

const char *fm_mesh_landmark_name(const fm_mesh *mesh, uint32_t landmark)
{
    return mesh && landmark < mesh->landmark_count ? mesh->landmarks[landmark].name : NULL;
}

uint32_t fm_mesh_landmark_vertex(const fm_mesh *mesh, uint32_t landmark)
{
    return mesh && landmark < mesh->landmark_count ? mesh->landmarks[landmark].vertex : 0;
}
