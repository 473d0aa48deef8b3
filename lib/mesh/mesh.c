/* Mesh: validated copy of the caller's geometry, vertex groups and landmarks. */
#include "mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "names.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#elif defined(__aarch64__) && defined(__ARM_NEON)
#include <arm_neon.h>
#endif

#if defined(__GNUC__) || defined(__clang__)
#define FM_ALIGNED_16 __attribute__((aligned(16)))
#else
#define FM_ALIGNED_16
#endif

#define FN "fm_mesh_create"

void fm_mesh_desc_default(fm_mesh_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
    desc->position_stride = 12;
}

void fm__mesh_describe(const fm_mesh *mesh, float *positions, uint32_t *sizes, fm_mesh_desc *md)
{
    for (uint32_t v = 0; v < mesh->vertex_count; v++) {
        positions[3 * (size_t)v] = mesh->x[v];
        positions[3 * (size_t)v + 1] = mesh->y[v];
        positions[3 * (size_t)v + 2] = mesh->z[v];
    }
    for (uint32_t p = 0; p < mesh->polygon_count; p++)
        sizes[p] = mesh->polygon_first[p + 1] - mesh->polygon_first[p];
    fm_mesh_desc_default(md);
    md->vertex_count = mesh->vertex_count;
    md->positions = positions;
    md->position_stride = 3 * sizeof(float);
    md->polygon_count = mesh->polygon_count;
    md->polygon_sizes = sizes;
    md->indices = mesh->indices;
    md->index_count = mesh->index_count;
    md->corner_uvs = mesh->corner_uvs;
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

/* ---------------------------------------------------------------------------------------------
 * Validation: everything is checked before anything is allocated. */

static uint32_t corners_of(const fm_mesh_desc *d, uint32_t p)
{
    return d->polygon_sizes ? d->polygon_sizes[p] : 3u;
}

/* An array the caller passes must sit at a multiple of its element's size (4 bytes for every
 * array of the mesh): C leaves reading it otherwise undefined. NULL passes. */
static fm_result check_aligned(const void *array, size_t elem, const char *name, fm_error *err)
{
    if ((uintptr_t)array % elem == 0)
        return FM_OK;
    return fm__fail(err, FM_ERR_MISALIGNED, FN ": %s must be %u-byte aligned (got %p)", name,
                    (unsigned)elem, array);
}

static fm_result check_positions(const fm_mesh_desc *d, fm_error *err)
{
    if (d->vertex_count == 0)
        return fm__fail(err, FM_ERR_NO_VERTICES, FN ": the mesh has no vertices");
    if (d->vertex_count > UINT32_MAX - FM_PAD_FLOATS)
        return fm__fail(err, FM_ERR_TOO_LARGE, FN ": %u vertices is too many",
                        (unsigned)d->vertex_count);
    if (!d->positions)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": positions is NULL");
    fm_result r = fm__check_buffer(d->positions, d->position_stride);
    if (r == FM_ERR_BAD_STRIDE)
        return fm__fail(err, r, FN ": position_stride must be >= 12 and a multiple of 4 (got %u)",
                        (unsigned)d->position_stride);
    if (r != FM_OK)
        return check_aligned(d->positions, sizeof *d->positions, "positions", err);
    for (uint32_t i = 0; i < d->vertex_count; i++) {
        const float *p = fm__at(d->positions, d->position_stride, i);
        for (int c = 0; c < 3; c++)
            if (!isfinite(p[c]))
                return fm__fail(err, FM_ERR_NOT_FINITE,
                                FN ": vertex %u has a non-finite coordinate %c", (unsigned)i,
                                "xyz"[c]);
    }
    return FM_OK;
}

static fm_result check_polygons(const fm_mesh_desc *d, fm_error *err)
{
    fm_result r = check_aligned(d->polygon_sizes, sizeof *d->polygon_sizes, "polygon_sizes", err);
    if (r == FM_OK)
        r = check_aligned(d->indices, sizeof *d->indices, "indices", err);
    if (r == FM_OK)
        r = check_aligned(d->corner_uvs, sizeof *d->corner_uvs, "corner_uvs", err);
    if (r != FM_OK)
        return r;
    uint64_t corners = 0;
    for (uint32_t p = 0; p < d->polygon_count; p++) {
        uint32_t n = corners_of(d, p);
        if (n < 3)
            return fm__fail(err, FM_ERR_DEGENERATE,
                            FN ": polygon %u has %u corners, expected at least 3", (unsigned)p,
                            (unsigned)n);
        corners += n;
        /* Stop at the first polygon past index_count: a polygon_count far too large would
         * otherwise be walked to its end (4.3e9 polygons for UINT32_MAX). */
        if (corners > d->index_count)
            return fm__fail(err, FM_ERR_INVALID_ARG,
                            FN ": polygon %u ends at corner %llu, past index_count %u "
                               "(polygon_count is %u)%s",
                            (unsigned)p, (unsigned long long)corners, (unsigned)d->index_count,
                            (unsigned)d->polygon_count,
                            d->polygon_sizes ? ""
                                             : " (polygon_sizes is NULL, so every polygon is a "
                                               "triangle)");
    }
    if (corners != d->index_count)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        FN ": the polygons have %llu corners but index_count is %u%s",
                        (unsigned long long)corners, (unsigned)d->index_count,
                        d->polygon_sizes ? ""
                                         : " (polygon_sizes is NULL, so every polygon is a "
                                           "triangle)");
    if (d->index_count > 0 && !d->indices)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": indices is NULL");

    uint32_t first = 0;
    for (uint32_t p = 0; p < d->polygon_count; p++) {
        uint32_t n = corners_of(d, p);
        for (uint32_t k = 0; k < n; k++)
            if (d->indices[first + k] >= d->vertex_count)
                return fm__fail(err, FM_ERR_INDEX_RANGE,
                                FN ": polygon %u corner %u is vertex %u, but the mesh has %u "
                                   "vertices",
                                (unsigned)p, (unsigned)k, (unsigned)d->indices[first + k],
                                (unsigned)d->vertex_count);
        if (fm__polygon_is_degenerate(d->indices + first, n))
            return fm__fail(err, FM_ERR_DEGENERATE,
                            FN ": polygon %u has fewer than 3 distinct vertices", (unsigned)p);
        first += n;
    }
    if (d->corner_uvs)
        for (size_t i = 0; i < 2 * (size_t)d->index_count; i++)
            if (!isfinite(d->corner_uvs[i]))
                return fm__fail(err, FM_ERR_NOT_FINITE, FN ": corner %u has a non-finite uv",
                                (unsigned)(i / 2));
    return FM_OK;
}

static int name_ok(const char *name) { return name && name[0] != '\0'; }

static fm_result check_group(const fm_mesh_desc *d, uint32_t g, fm_error *err)
{
    const fm_vertex_group_desc *gd = &d->groups[g];
    if (!name_ok(gd->name))
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": groups[%u] has no name", (unsigned)g);
    if (gd->count > 0 && !gd->vertices)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        FN ": group '%s' has %u vertices but vertices is NULL", gd->name,
                        (unsigned)gd->count);
    if ((uintptr_t)gd->vertices % sizeof *gd->vertices != 0 ||
        (uintptr_t)gd->weights % sizeof *gd->weights != 0)
        return fm__fail(err, FM_ERR_MISALIGNED,
                        FN ": group '%s': vertices and weights must be 4-byte aligned (got %p "
                           "and %p)",
                        gd->name, (const void *)gd->vertices, (const void *)gd->weights);
    for (uint32_t k = 0; k < gd->count; k++) {
        if (gd->vertices[k] >= d->vertex_count)
            return fm__fail(err, FM_ERR_INDEX_RANGE,
                            FN ": group '%s' lists vertex %u, but the mesh has %u vertices",
                            gd->name, (unsigned)gd->vertices[k], (unsigned)d->vertex_count);
        if (gd->weights && !isfinite(gd->weights[k]))
            return fm__fail(err, FM_ERR_NOT_FINITE, FN ": group '%s' weight %u is not finite",
                            gd->name, (unsigned)k);
        if (gd->weights && (gd->weights[k] < 0.0f || gd->weights[k] > 1.0f))
            return fm__fail(err, FM_ERR_RANGE,
                            FN ": group '%s' weight %u must be in [0, 1] (got %g)", gd->name,
                            (unsigned)k, (double)gd->weights[k]);
    }
    return FM_OK;
}

static fm_result check_groups_and_landmarks(const fm_mesh_desc *d, fm_error *err)
{
    if (d->group_count > 0 && !d->groups)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": groups is NULL");
    for (uint32_t g = 0; g < d->group_count; g++) {
        fm_result r = check_group(d, g, err);
        if (r != FM_OK)
            return r;
    }
    if (d->landmark_count > 0 && !d->landmarks)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": landmarks is NULL");
    for (uint32_t l = 0; l < d->landmark_count; l++) {
        const fm_landmark_desc *ld = &d->landmarks[l];
        if (!name_ok(ld->name))
            return fm__fail(err, FM_ERR_INVALID_ARG, FN ": landmarks[%u] has no name", (unsigned)l);
        if (ld->vertex >= d->vertex_count)
            return fm__fail(err, FM_ERR_INDEX_RANGE,
                            FN ": landmark '%s' is vertex %u, but the mesh has %u vertices",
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
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    fm_result r = FM_OK;
    uint32_t first, second;
    for (uint32_t g = 0; g < d->group_count; g++)
        refs[g] = (fm__name_ref){d->groups[g].name, g};
    if (fm__sort_names(refs, d->group_count, &first, &second))
        r = fm__fail(err, FM_ERR_DUPLICATE_NAME,
                     FN ": groups[%u] and groups[%u] are both named '%s'", (unsigned)first,
                     (unsigned)second, d->groups[first].name);
    for (uint32_t l = 0; l < d->landmark_count && r == FM_OK; l++)
        refs[l] = (fm__name_ref){d->landmarks[l].name, l};
    if (r == FM_OK && fm__sort_names(refs, d->landmark_count, &first, &second))
        r = fm__fail(err, FM_ERR_DUPLICATE_NAME,
                     FN ": landmarks[%u] and landmarks[%u] are both named '%s'", (unsigned)first,
                     (unsigned)second, d->landmarks[first].name);
    fm__free(a, refs, size);
    return r;
}

/* ---------------------------------------------------------------------------------------------
 * Layout: the struct, then every array, in one block. */

static uint32_t padded_count(uint32_t vertex_count)
{
    return (vertex_count + FM_PAD_FLOATS - 1) / FM_PAD_FLOATS * FM_PAD_FLOATS;
}

/* Takes every array of the mesh described by d. While sizing, m is a scratch struct whose
 * group and landmark arrays do not exist yet, so their members' arrays go to a dummy. */
static void plan_mesh(fm__layout *l, const fm_mesh_desc *d, int with_source, fm_mesh *m)
{
    uint32_t padded = padded_count(d->vertex_count);
    FM_LAYOUT_TAKE(l, m->x, padded);
    FM_LAYOUT_TAKE(l, m->y, padded);
    FM_LAYOUT_TAKE(l, m->z, padded);
    FM_LAYOUT_TAKE(l, m->polygon_first, (size_t)d->polygon_count + 1);
    FM_LAYOUT_TAKE(l, m->indices, d->index_count);
    FM_LAYOUT_TAKE(l, m->vertex_polygon_first, (size_t)d->vertex_count + 1);
    FM_LAYOUT_TAKE(l, m->vertex_polygons, d->index_count);
    FM_LAYOUT_TAKE(l, m->rest_normals, 3 * (size_t)d->vertex_count);
    if (d->corner_uvs && d->index_count > 0)
        FM_LAYOUT_TAKE(l, m->corner_uvs, 2 * (size_t)d->index_count);
    else
        m->corner_uvs = NULL;
    FM_LAYOUT_TAKE(l, m->groups, d->group_count);
    FM_LAYOUT_TAKE(l, m->landmarks, d->landmark_count);
    if (with_source)
        FM_LAYOUT_TAKE(l, m->vertex_source, d->vertex_count);
    else
        m->vertex_source = NULL;
    for (uint32_t g = 0; g < d->group_count; g++) {
        fm__group dummy, *grp = l->block ? &m->groups[g] : &dummy;
        FM_LAYOUT_TAKE(l, grp->vertices, d->groups[g].count);
        FM_LAYOUT_TAKE(l, grp->weights, d->groups[g].count);
        FM_LAYOUT_TAKE(l, grp->name, strlen(d->groups[g].name) + 1);
    }
    for (uint32_t k = 0; k < d->landmark_count; k++) {
        fm__landmark dummy, *lm = l->block ? &m->landmarks[k] : &dummy;
        FM_LAYOUT_TAKE(l, lm->name, strlen(d->landmarks[k].name) + 1);
    }
}

/* Allocates the mesh's block and points every array into it; nothing is copied yet. */
static fm_result allocate_mesh(const fm_allocator *a, const fm_mesh_desc *d, int with_source,
                               fm_mesh **out, fm_error *err)
{
    fm_mesh scratch;
    fm__layout l = fm__layout_sizing();
    fm__layout_take(&l, 1, sizeof scratch);
    plan_mesh(&l, d, with_source, &scratch);
    if (l.overflow)
        return fm__fail(err, FM_ERR_TOO_LARGE, FN ": the mesh is too large");
    void *block = fm__alloc(a, l.size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory (%zu bytes)", l.size);
    size_t size = l.size;
    l = fm__layout_over(block);
    fm_mesh *m = fm__layout_take(&l, 1, sizeof *m);
    memset(m, 0, sizeof *m);
    plan_mesh(&l, d, with_source, m);
    m->allocator = *a;
    m->block_size = size;
    *out = m;
    return FM_OK;
}

/* ---------------------------------------------------------------------------------------------
 * Copying into the laid-out mesh */

static void copy_geometry(fm_mesh *m, const fm_mesh_desc *d)
{
    m->vertex_count = d->vertex_count;
    m->padded_count = padded_count(d->vertex_count);
    m->polygon_count = d->polygon_count;
    m->index_count = d->index_count;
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
        memcpy(m->corner_uvs, d->corner_uvs, 2 * (size_t)d->index_count * sizeof *m->corner_uvs);
}

/* The polygons around each vertex, by counting sort: walking the polygons in order lists each
 * vertex's polygons ascending. While filling, first[v + 1] is vertex v's cursor: it starts at
 * v's start and ends at v's end, which is where v + 1's run starts. */
static void build_adjacency(fm_mesh *m)
{
    uint32_t *first = m->vertex_polygon_first;
    memset(first, 0, ((size_t)m->vertex_count + 1) * sizeof *first);
    for (uint32_t k = 0; k < m->index_count; k++)
        first[m->indices[k] + 1]++;
    for (uint32_t v = 0; v < m->vertex_count; v++)
        first[v + 1] += first[v];
    /* first[v] is now the start of v's run: move the starts up one place to make the cursors. */
    for (uint32_t v = m->vertex_count; v > 0; v--)
        first[v] = first[v - 1];
    for (uint32_t p = 0; p < m->polygon_count; p++)
        for (uint32_t k = m->polygon_first[p]; k < m->polygon_first[p + 1]; k++)
            m->vertex_polygons[first[m->indices[k] + 1]++] = p;
    first[0] = 0;
}

typedef struct vertex_weight {
    uint32_t vertex;
    float weight;
} vertex_weight;

static int by_vertex(const void *a, const void *b)
{
    uint32_t va = ((const vertex_weight *)a)->vertex, vb = ((const vertex_weight *)b)->vertex;
    return (va > vb) - (va < vb);
}

/* Copies group gd into the mesh's next group, sorted by vertex, via the scratch array. Fails on
 * a vertex listed twice. */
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
            return fm__fail(err, FM_ERR_INVALID_ARG, FN ": group '%s' lists vertex %u twice",
                            gd->name, (unsigned)scratch[k].vertex);
        g->vertices[k] = scratch[k].vertex;
        g->weights[k] = scratch[k].weight;
    }
    g->count = gd->count;
    strcpy(g->name, gd->name);
    m->group_count++;
    return FM_OK;
}

static fm_result copy_groups(fm_mesh *m, const fm_mesh_desc *d, fm_error *err)
{
    size_t largest = 0;
    for (uint32_t g = 0; g < d->group_count; g++)
        if (d->groups[g].count > largest)
            largest = d->groups[g].count;
    size_t size = largest * sizeof(vertex_weight);
    vertex_weight *scratch = largest ? fm__alloc(&m->allocator, size) : NULL;
    if (largest && !scratch)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory (%zu bytes)", size);
    fm_result r = FM_OK;
    for (uint32_t g = 0; g < d->group_count && r == FM_OK; g++)
        r = copy_group(m, &d->groups[g], scratch, err);
    fm__free(&m->allocator, scratch, size);
    return r;
}

static void copy_landmarks(fm_mesh *m, const fm_mesh_desc *d)
{
    for (uint32_t k = 0; k < d->landmark_count; k++) {
        strcpy(m->landmarks[k].name, d->landmarks[k].name);
        m->landmarks[k].vertex = d->landmarks[k].vertex;
    }
    m->landmark_count = d->landmark_count;
}

fm_result fm_mesh_create(const fm_mesh_desc *desc, fm_mesh **out_mesh, fm_error *err)
{
    return fm__mesh_create_with_source(desc, NULL, out_mesh, err);
}

fm_result fm__mesh_create_with_source(const fm_mesh_desc *desc, const uint32_t *source,
                                      fm_mesh **out_mesh, fm_error *err)
{
    if (out_mesh)
        *out_mesh = NULL;
    if (!out_mesh)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": out_mesh must not be NULL");
    fm_mesh_desc d;
    fm_mesh_desc_default(&d);
    fm_result r = fm__desc_read(err, FN, "desc", &d, sizeof d, desc);
    if (r == FM_OK)
        r = check_positions(&d, err);
    if (r == FM_OK)
        r = check_polygons(&d, err);
    if (r == FM_OK)
        r = check_groups_and_landmarks(&d, err);
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    if (r == FM_OK)
        r = check_unique_names(&a, &d, err);
    fm_mesh *m = NULL;
    if (r == FM_OK)
        r = allocate_mesh(&a, &d, source != NULL, &m, err);
    if (r == FM_OK) {
        copy_geometry(m, &d);
        build_adjacency(m);
        /* The caller's positions are the mesh's rest positions, bit for bit. */
        fm__mesh_gather_normals(m, d.positions, d.position_stride, NULL, 0, m->vertex_count,
                                m->rest_normals, 3 * sizeof(float));
        r = copy_groups(m, &d, err);
    }
    if (r != FM_OK) {
        fm_mesh_destroy(m);
        return r;
    }
    copy_landmarks(m, &d);
    if (source)
        memcpy(m->vertex_source, source, (size_t)d.vertex_count * sizeof *source);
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

/* ---------------------------------------------------------------------------------------------
 * Queries */

fm_result fm_mesh_get_info(const fm_mesh *mesh, fm_mesh_info *info)
{
    if (!mesh || !info)
        return FM_ERR_INVALID_ARG;
    fm_mesh_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = (uint32_t)sizeof local;
    local.vertex_count = mesh->vertex_count;
    local.polygon_count = mesh->polygon_count;
    local.index_count = mesh->index_count;
    local.group_count = mesh->group_count;
    local.landmark_count = mesh->landmark_count;
    memcpy(local.bounds_min, mesh->bounds_min, sizeof local.bounds_min);
    memcpy(local.bounds_max, mesh->bounds_max, sizeof local.bounds_max);
    local.indices = mesh->indices;
    local.polygon_first = mesh->polygon_first;
    local.corner_uvs = mesh->corner_uvs;
    local.vertex_source = mesh->vertex_source;
    return fm__info_write(info, &local, sizeof local);
}

fm_result fm_mesh_get_positions(const fm_mesh *mesh, float *out, uint32_t stride)
{
    if (!mesh || !out)
        return FM_ERR_INVALID_ARG;
    fm_result r = fm__check_buffer(out, stride);
    if (r != FM_OK)
        return r;
    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        float *p = fm__at_mut(out, stride, i);
        p[0] = mesh->x[i];
        p[1] = mesh->y[i];
        p[2] = mesh->z[i];
    }
    return FM_OK;
}

/* The polygon's Newell normal (its length is twice the area): exact for planar polygons, a good
 * average for warped ones. The edge terms are added in corner order from the edge (corner 0,
 * corner 1), as release 0.2 added them, which keeps its normals bit for bit. */
static inline void newell(const fm_mesh *restrict mesh, const unsigned char *positions,
                          uint32_t stride, uint32_t p, float *nx, float *ny, float *nz)
{
    const uint32_t *restrict idx = mesh->indices + mesh->polygon_first[p];
    uint32_t count = mesh->polygon_first[p + 1] - mesh->polygon_first[p];
    const float *pi = (const float *)(const void *)(positions + (size_t)idx[0] * stride);
    float xi = pi[0], yi = pi[1], zi = pi[2];
    float x0 = xi, y0 = yi, z0 = zi;
    float sx = 0.0f, sy = 0.0f, sz = 0.0f;
    for (uint32_t k = 1; k <= count; k++) {
        float xj = x0, yj = y0, zj = z0;
        if (k < count) {
            const float *pj = (const float *)(const void *)(positions + (size_t)idx[k] * stride);
            xj = pj[0], yj = pj[1], zj = pj[2];
        }
        sx += (yi - yj) * (zi + zj);
        sy += (zi - zj) * (xi + xj);
        sz += (xi - xj) * (yi + yj);
        xi = xj, yi = yj, zi = zj;
    }
    *nx = sx, *ny = sy, *nz = sz;
}

/* The gather works in chunks of vertices. A chunk first computes the Newell normals of the
 * polygons between the lowest and the highest one around its vertices into a window on the
 * stack, when that window is small and not wider than the chunk's own polygon references (a
 * mesh whose polygons and vertices run in a similar order, as most do); each vertex then sums
 * its polygons' normals from the window, or recomputes them when there is none: the same
 * function of the same positions, so the same bits either way. The sums wait in separate x, y,
 * z arrays, are normalised together and written once. */
#define GATHER_CHUNK 128u
#define GATHER_WINDOW 1024u

/* Normalises n vectors in place (n a multiple of 4): v / |v|, or (0, 0, 0) when |v| is zero or
 * not finite. The vector paths compute exactly what the scalar one does: IEEE square root and
 * division are correctly rounded in every lane. A lane that fails the check is divided by 1,
 * not by its length, so that padding and zero-area vertices raise no invalid-operation flag
 * (a program trapping floating-point exceptions would stop there). */
static void normalise(float *restrict x, float *restrict y, float *restrict z, uint32_t n)
{
#if defined(__SSE2__)
    const __m128 zero = _mm_setzero_ps(), inf = _mm_set1_ps(INFINITY), one = _mm_set1_ps(1.0f);
    for (uint32_t i = 0; i < n; i += 4) {
        __m128 vx = _mm_load_ps(x + i), vy = _mm_load_ps(y + i), vz = _mm_load_ps(z + i);
        __m128 len = _mm_sqrt_ps(
            _mm_add_ps(_mm_add_ps(_mm_mul_ps(vx, vx), _mm_mul_ps(vy, vy)), _mm_mul_ps(vz, vz)));
        __m128 ok = _mm_and_ps(_mm_cmpgt_ps(len, zero), _mm_cmplt_ps(len, inf));
        __m128 by = _mm_or_ps(_mm_and_ps(ok, len), _mm_andnot_ps(ok, one));
        _mm_store_ps(x + i, _mm_and_ps(ok, _mm_div_ps(vx, by)));
        _mm_store_ps(y + i, _mm_and_ps(ok, _mm_div_ps(vy, by)));
        _mm_store_ps(z + i, _mm_and_ps(ok, _mm_div_ps(vz, by)));
    }
#elif defined(__aarch64__) && defined(__ARM_NEON)
    const float32x4_t zero = vdupq_n_f32(0.0f), inf = vdupq_n_f32(INFINITY);
    const float32x4_t one = vdupq_n_f32(1.0f);
    for (uint32_t i = 0; i < n; i += 4) {
        float32x4_t vx = vld1q_f32(x + i), vy = vld1q_f32(y + i), vz = vld1q_f32(z + i);
        float32x4_t len = vsqrtq_f32(
            vaddq_f32(vaddq_f32(vmulq_f32(vx, vx), vmulq_f32(vy, vy)), vmulq_f32(vz, vz)));
        uint32x4_t ok = vandq_u32(vcgtq_f32(len, zero), vcltq_f32(len, inf));
        float32x4_t by = vbslq_f32(ok, len, one);
        vst1q_f32(x + i, vreinterpretq_f32_u32(
                             vandq_u32(ok, vreinterpretq_u32_f32(vdivq_f32(vx, by)))));
        vst1q_f32(y + i, vreinterpretq_f32_u32(
                             vandq_u32(ok, vreinterpretq_u32_f32(vdivq_f32(vy, by)))));
        vst1q_f32(z + i, vreinterpretq_f32_u32(
                             vandq_u32(ok, vreinterpretq_u32_f32(vdivq_f32(vz, by)))));
    }
#else
    for (uint32_t i = 0; i < n; i++) {
        float len = sqrtf(x[i] * x[i] + y[i] * y[i] + z[i] * z[i]);
        int ok = len > 0.0f && len < INFINITY;
        x[i] = ok ? x[i] / len : 0.0f;
        y[i] = ok ? y[i] / len : 0.0f;
        z[i] = ok ? z[i] / len : 0.0f;
    }
#endif
}

void fm__mesh_gather_normals(const fm_mesh *mesh, const float *positions, uint32_t position_stride,
                             const uint32_t *list, uint32_t begin, uint32_t end, float *out,
                             uint32_t out_stride)
{
    const uint32_t *restrict first = mesh->vertex_polygon_first;
    const uint32_t *restrict around = mesh->vertex_polygons;
    const unsigned char *pos = (const unsigned char *)positions;
    FM_ALIGNED_16 float wx[GATHER_WINDOW], wy[GATHER_WINDOW], wz[GATHER_WINDOW];
    FM_ALIGNED_16 float sx[GATHER_CHUNK], sy[GATHER_CHUNK], sz[GATHER_CHUNK];
    for (uint32_t c0 = begin; c0 < end; c0 += GATHER_CHUNK) {
        uint32_t n = end - c0 < GATHER_CHUNK ? end - c0 : GATHER_CHUNK;
        uint32_t lo = UINT32_MAX, hi = 0, refs = 0;
        for (uint32_t k = 0; k < n; k++) {
            uint32_t v = list ? list[c0 + k] : c0 + k;
            uint32_t a0 = first[v], a1 = first[v + 1];
            if (a0 == a1)
                continue;
            lo = around[a0] < lo ? around[a0] : lo;
            hi = around[a1 - 1] > hi ? around[a1 - 1] : hi;
            refs += a1 - a0;
        }
        int windowed = lo <= hi && hi - lo < GATHER_WINDOW && hi - lo < refs;
        if (windowed)
            for (uint32_t p = lo; p <= hi; p++)
                newell(mesh, pos, position_stride, p, &wx[p - lo], &wy[p - lo], &wz[p - lo]);
        for (uint32_t k = 0; k < n; k++) {
            uint32_t v = list ? list[c0 + k] : c0 + k;
            float ax = 0.0f, ay = 0.0f, az = 0.0f;
            for (uint32_t a = first[v]; a < first[v + 1]; a++) {
                float nx, ny, nz;
                if (windowed) {
                    nx = wx[around[a] - lo], ny = wy[around[a] - lo], nz = wz[around[a] - lo];
                } else {
                    newell(mesh, pos, position_stride, around[a], &nx, &ny, &nz);
                }
                ax += nx;
                ay += ny;
                az += nz;
            }
            sx[k] = ax, sy[k] = ay, sz[k] = az;
        }
        uint32_t padded = (n + 3) & ~3u;
        for (uint32_t k = n; k < padded; k++)
            sx[k] = sy[k] = sz[k] = 0.0f;
        normalise(sx, sy, sz, padded);
        for (uint32_t k = 0; k < n; k++) {
            float *o = fm__at_mut(out, out_stride, list ? list[c0 + k] : c0 + k);
            o[0] = sx[k], o[1] = sy[k], o[2] = sz[k];
        }
    }
}

void fm__mesh_copy_rest_normals(const fm_mesh *mesh, uint32_t begin, uint32_t end, float *out,
                                uint32_t out_stride)
{
    const float *restrict rest = mesh->rest_normals;
    if (out_stride == 3 * sizeof(float)) {
        memcpy(out + 3 * (size_t)begin, rest + 3 * (size_t)begin,
               3 * sizeof(float) * (size_t)(end - begin));
        return;
    }
    for (uint32_t i = begin; i < end; i++) {
        float *n = fm__at_mut(out, out_stride, i);
        n[0] = rest[3 * (size_t)i];
        n[1] = rest[3 * (size_t)i + 1];
        n[2] = rest[3 * (size_t)i + 2];
    }
}

/* The whole mesh at once, polygon by polygon: each polygon's Newell normal is added to its
 * corners' slots of out, in ascending polygon order, then every slot is normalised. A vertex
 * therefore receives the same sums in the same order as the gather and gets the same bits; on
 * the built-in face this is faster than the gather, which computes each polygon once per
 * corner or through its window. */
static void scatter_normals(const fm_mesh *restrict mesh, const float *positions,
                            uint32_t position_stride, float *out, uint32_t out_stride)
{
    const unsigned char *pos = (const unsigned char *)positions;
    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        float *n = fm__at_mut(out, out_stride, i);
        n[0] = n[1] = n[2] = 0.0f;
    }
    for (uint32_t p = 0; p < mesh->polygon_count; p++) {
        float nx, ny, nz;
        newell(mesh, pos, position_stride, p, &nx, &ny, &nz);
        for (uint32_t k = mesh->polygon_first[p]; k < mesh->polygon_first[p + 1]; k++) {
            float *n = fm__at_mut(out, out_stride, mesh->indices[k]);
            n[0] += nx;
            n[1] += ny;
            n[2] += nz;
        }
    }
    for (uint32_t i = 0; i < mesh->vertex_count; i++) {
        float *n = fm__at_mut(out, out_stride, i);
        float len = sqrtf(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        int ok = len > 0.0f && len < INFINITY;
        n[0] = ok ? n[0] / len : 0.0f;
        n[1] = ok ? n[1] / len : 0.0f;
        n[2] = ok ? n[2] / len : 0.0f;
    }
}

#if defined(__SSE2__) || (defined(__aarch64__) && defined(__ARM_NEON))
/* The vector form of scatter_normals, for meshes of up to SCATTER_VERTICES vertices: the sums
 * wait on the stack, 4 floats a vertex (x, y, z, 0), so that adding a polygon's normal to a
 * corner is one vector addition. A polygon's Newell normal is computed in the lanes of one
 * vector: lane 0 sums (yi - yj) * (zi + zj), lane 1 (zi - zj) * (xi + xj), lane 2
 * (xi - xj) * (yi + yj), from the same products and in the same edge order as newell(), so
 * each lane rounds as the scalar code does and the normals keep its bits. Each corner is
 * loaded once as (y, z, x, 0) and permuted to (z, x, y, 0). Lane 3 holds 0 throughout, so it
 * raises no floating-point flag of its own, and positions are read 12 bytes a vertex, never
 * past the last one. The vertex sums are normalised four at a time by normalise(). The stack
 * holds 16 bytes a vertex (25.6 KB at most); larger meshes take the scalar scatter. */
#define SCATTER_VERTICES 1600u

#if defined(__SSE2__)
typedef __m128 v4;
static inline v4 v4_zero(void) { return _mm_setzero_ps(); }
static inline v4 v4_add(v4 a, v4 b) { return _mm_add_ps(a, b); }
static inline v4 v4_sub(v4 a, v4 b) { return _mm_sub_ps(a, b); }
static inline v4 v4_mul(v4 a, v4 b) { return _mm_mul_ps(a, b); }
static inline v4 v4_load(const float *p) { return _mm_load_ps(p); }
static inline void v4_store(float *p, v4 a) { _mm_store_ps(p, a); }
/* (y, z, x, 0) of the position at p. */
static inline v4 load_yzx(const float *p)
{
    __m128 yz = _mm_castsi128_ps(_mm_loadl_epi64((const __m128i *)(const void *)(p + 1)));
    return _mm_movelh_ps(yz, _mm_load_ss(p));
}
/* (z, x, y, 0) from (y, z, x, 0). */
static inline v4 yzx_to_zxy(v4 a) { return _mm_shuffle_ps(a, a, _MM_SHUFFLE(3, 0, 2, 1)); }
#else
typedef float32x4_t v4;
static inline v4 v4_zero(void) { return vdupq_n_f32(0.0f); }
static inline v4 v4_add(v4 a, v4 b) { return vaddq_f32(a, b); }
static inline v4 v4_sub(v4 a, v4 b) { return vsubq_f32(a, b); }
static inline v4 v4_mul(v4 a, v4 b) { return vmulq_f32(a, b); }
static inline v4 v4_load(const float *p) { return vld1q_f32(p); }
static inline void v4_store(float *p, v4 a) { vst1q_f32(p, a); }
static inline v4 load_yzx(const float *p)
{
    return vcombine_f32(vld1_f32(p + 1), vld1_lane_f32(p, vdup_n_f32(0.0f), 0));
}
static inline v4 yzx_to_zxy(v4 a)
{
    static const uint8_t order[16] = {4, 5, 6, 7, 8, 9, 10, 11, 0, 1, 2, 3, 12, 13, 14, 15};
    return vreinterpretq_f32_u8(vqtbl1q_u8(vreinterpretq_u8_f32(a), vld1q_u8(order)));
}
#endif

/* The Newell term of the edge from corner i to corner j, in the lanes as above. */
static inline v4 edge_term(v4 ai, v4 bi, v4 aj, v4 bj)
{
    return v4_mul(v4_sub(ai, aj), v4_add(bi, bj));
}

static int scatter_normals_vector(const fm_mesh *restrict mesh, const float *positions,
                                  uint32_t position_stride, float *out, uint32_t out_stride)
{
    uint32_t vertex_count = mesh->vertex_count;
    if (vertex_count > SCATTER_VERTICES)
        return 0;
    FM_ALIGNED_16 float sum[4 * SCATTER_VERTICES];
    uint32_t padded = (vertex_count + 3) & ~3u;
    memset(sum, 0, 4 * sizeof(float) * (size_t)padded);
    const unsigned char *pos = (const unsigned char *)positions;
    const uint32_t *restrict first = mesh->polygon_first;
    const uint32_t *restrict indices = mesh->indices;
#define CORNER(v) ((const float *)(const void *)(pos + (size_t)(v) * position_stride))
#define ADD_TO(v, n) (v4_store(sum + 4 * (size_t)(v), v4_add(v4_load(sum + 4 * (size_t)(v)), n)))
    for (uint32_t p = 0; p < mesh->polygon_count; p++) {
        const uint32_t *restrict idx = indices + first[p];
        uint32_t count = first[p + 1] - first[p];
        v4 a0 = load_yzx(CORNER(idx[0])), b0 = yzx_to_zxy(a0);
        v4 a1 = load_yzx(CORNER(idx[1])), b1 = yzx_to_zxy(a1);
        v4 a2 = load_yzx(CORNER(idx[2])), b2 = yzx_to_zxy(a2);
        v4 n = v4_add(v4_zero(), edge_term(a0, b0, a1, b1));
        n = v4_add(n, edge_term(a1, b1, a2, b2));
        if (count == 4) {
            v4 a3 = load_yzx(CORNER(idx[3])), b3 = yzx_to_zxy(a3);
            n = v4_add(n, edge_term(a2, b2, a3, b3));
            n = v4_add(n, edge_term(a3, b3, a0, b0));
            ADD_TO(idx[0], n);
            ADD_TO(idx[1], n);
            ADD_TO(idx[2], n);
            ADD_TO(idx[3], n);
            continue;
        }
        v4 ai = a2, bi = b2;
        for (uint32_t k = 3; k < count; k++) {
            v4 aj = load_yzx(CORNER(idx[k])), bj = yzx_to_zxy(aj);
            n = v4_add(n, edge_term(ai, bi, aj, bj));
            ai = aj, bi = bj;
        }
        n = v4_add(n, edge_term(ai, bi, a0, b0));
        for (uint32_t k = 0; k < count; k++)
            ADD_TO(idx[k], n);
    }
#undef ADD_TO
#undef CORNER
    /* Four vertices at a time to x, y, z rows, normalised as normalise() does, and back. */
    for (uint32_t i = 0; i < padded; i += 4) {
        FM_ALIGNED_16 float x[4], y[4], z[4];
        for (uint32_t k = 0; k < 4; k++) {
            x[k] = sum[4 * (i + k)];
            y[k] = sum[4 * (i + k) + 1];
            z[k] = sum[4 * (i + k) + 2];
        }
        normalise(x, y, z, 4);
        for (uint32_t k = 0; k < 4 && i + k < vertex_count; k++) {
            float *o = fm__at_mut(out, out_stride, i + k);
            o[0] = x[k], o[1] = y[k], o[2] = z[k];
        }
    }
    return 1;
}
#else
static int scatter_normals_vector(const fm_mesh *mesh, const float *positions,
                                  uint32_t position_stride, float *out, uint32_t out_stride)
{
    (void)mesh, (void)positions, (void)position_stride, (void)out, (void)out_stride;
    return 0;
}
#endif

void fm__mesh_normals(const fm_mesh *mesh, const float *positions, uint32_t position_stride,
                      float *out, uint32_t out_stride)
{
    if (!scatter_normals_vector(mesh, positions, position_stride, out, out_stride))
        scatter_normals(mesh, positions, position_stride, out, out_stride);
}

fm_result fm_mesh_compute_normals_range(const fm_mesh *mesh, const float *positions,
                                        uint32_t position_stride, uint32_t begin, uint32_t end,
                                        float *out, uint32_t out_stride)
{
    if (!mesh || !out)
        return FM_ERR_INVALID_ARG;
    fm_result r = fm__check_buffer(out, out_stride);
    if (r == FM_OK && positions)
        r = fm__check_buffer(positions, position_stride);
    if (r != FM_OK)
        return r;
    if (begin > end || end > mesh->vertex_count)
        return FM_ERR_INDEX_RANGE;
    /* The rest normals were gathered from the rest positions at creation: the same bits. */
    if (positions && begin == 0 && end == mesh->vertex_count)
        fm__mesh_normals(mesh, positions, position_stride, out, out_stride);
    else if (positions)
        fm__mesh_gather_normals(mesh, positions, position_stride, NULL, begin, end, out,
                                out_stride);
    else
        fm__mesh_copy_rest_normals(mesh, begin, end, out, out_stride);
    return FM_OK;
}

fm_result fm_mesh_compute_normals(const fm_mesh *mesh, const float *positions,
                                  uint32_t position_stride, float *out, uint32_t out_stride)
{
    if (!mesh)
        return FM_ERR_INVALID_ARG;
    return fm_mesh_compute_normals_range(mesh, positions, position_stride, 0, mesh->vertex_count,
                                         out, out_stride);
}

fm_result fm_mesh_get_group(const fm_mesh *mesh, uint32_t group, fm_vertex_group_desc *out)
{
    if (!mesh || !out)
        return FM_ERR_INVALID_ARG;
    if (group >= mesh->group_count)
        return FM_ERR_INDEX_RANGE;
    const fm__group *g = &mesh->groups[group];
    out->name = g->name;
    out->vertices = g->vertices;
    out->weights = g->weights;
    out->count = g->count;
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

fm_result fm_mesh_get_landmark(const fm_mesh *mesh, uint32_t landmark, fm_landmark_desc *out)
{
    if (!mesh || !out)
        return FM_ERR_INVALID_ARG;
    if (landmark >= mesh->landmark_count)
        return FM_ERR_INDEX_RANGE;
    out->name = mesh->landmarks[landmark].name;
    out->vertex = mesh->landmarks[landmark].vertex;
    return FM_OK;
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
