/* The mesh's private layout, shared with the muscle layer, kernels and file writers. */
#ifndef FM_MESH_H
#define FM_MESH_H

#include "alloc.h"

/* SoA rows are padded to a multiple of this many floats (64 bytes: one AVX-512 register). */
#define FM_PAD_FLOATS 16u

typedef struct fm__group {
    char *name;
    uint32_t count;
    uint32_t *vertices; /* ascending */
    float *weights;     /* parallel to vertices */
} fm__group;

typedef struct fm__landmark {
    char *name;
    uint32_t vertex;
} fm__landmark;

struct fm_mesh {
    fm_allocator allocator;
    size_t block_size; /* the single allocation holding this struct and its arrays */
    uint32_t vertex_count;
    uint32_t padded_count; /* vertex_count rounded up to FM_PAD_FLOATS */
    float *x, *y, *z;      /* rest positions, structure of arrays, 64-byte aligned */
    uint32_t polygon_count;
    uint32_t index_count;
    uint32_t *polygon_first; /* polygon_count + 1 offsets into indices */
    uint32_t *indices;
    /* The polygons around each vertex: those of vertex v are
     * vertex_polygons[vertex_polygon_first[v] .. vertex_polygon_first[v + 1]), ascending, a
     * polygon once per corner it has at v (vertex_count + 1 offsets, index_count entries). */
    uint32_t *vertex_polygon_first;
    uint32_t *vertex_polygons;
    float *rest_normals; /* x, y, z of each vertex's rest normal, 3 floats a vertex */
    float *corner_uvs;   /* 2 per corner, or NULL */
    uint32_t group_count;
    fm__group *groups;
    uint32_t landmark_count;
    fm__landmark *landmarks;
    float bounds_min[3];
    float bounds_max[3];
    /* The input vertex each vertex copies (vertex_count entries) when fm_mesh_prepare cut the
     * mesh, else NULL; see fm_mesh_info. */
    uint32_t *vertex_source;
};

/* fm_mesh_create that also keeps a copy of `source` (desc->vertex_count entries: the vertex of
 * the mesh this one was made from that each vertex copies; not checked) as the mesh's
 * vertex_source. NULL source: exactly fm_mesh_create. Messages are fm_mesh_create's. */
fm_result fm__mesh_create_with_source(const fm_mesh_desc *desc, const uint32_t *source,
                                      fm_mesh **out_mesh, fm_error *err);

/* Normals of the vertices list[begin .. end) (list NULL: the vertices begin .. end) of the mesh
 * posed at positions (x, y, z at positions + i * position_stride), written at
 * out + v * out_stride. Each vertex gathers the Newell normals of the polygons around it in
 * ascending order and normalises the sum, so every call gives a vertex the same bits, whatever
 * the list or range it comes in; a zero or non-finite sum gives (0, 0, 0). out may be the
 * positions' buffer at another offset. Arguments are not checked. */
void fm__mesh_gather_normals(const fm_mesh *mesh, const float *positions, uint32_t position_stride,
                             const uint32_t *list, uint32_t begin, uint32_t end, float *out,
                             uint32_t out_stride);

/* The normals of every vertex, as fm__mesh_gather_normals gives them (the same bits), computed
 * polygon by polygon (into sums on the stack, with SSE2 or NEON, for meshes of up to 1600
 * vertices; into out otherwise), which is faster for the whole mesh. Arguments are not
 * checked. */
void fm__mesh_normals(const fm_mesh *mesh, const float *positions, uint32_t position_stride,
                      float *out, uint32_t out_stride);

/* Copies the rest normals of the vertices [begin, end) to out + v * out_stride. */
void fm__mesh_copy_rest_normals(const fm_mesh *mesh, uint32_t begin, uint32_t end, float *out,
                                uint32_t out_stride);

/* Describes the mesh's geometry in *md (fm_mesh_desc_default, then its vertices, polygons,
 * indices and corner UVs), for creating a changed copy of it: positions (3 floats a vertex) and
 * sizes (one a polygon) are the caller's scratch arrays, filled here and freed by the caller
 * after fm_mesh_create; the indices and UVs stay the mesh's. Groups, landmarks and the
 * allocator are left to the caller. */
void fm__mesh_describe(const fm_mesh *mesh, float *positions, uint32_t *sizes, fm_mesh_desc *md);

/* 1 when the n corners name fewer than 3 distinct vertices. */
int fm__polygon_is_degenerate(const uint32_t *indices, uint32_t n);

/* First position k in the ascending list with list[k] >= v (count when there is none). */
static inline uint32_t fm__lower_bound(const uint32_t *list, uint32_t count, uint32_t v)
{
    uint32_t lo = 0, hi = count;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        if (list[mid] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

/* The weight of vertex v in the group, 0 when v is not in it. */
static inline float fm__group_weight(const fm__group *group, uint32_t v)
{
    uint32_t lo = fm__lower_bound(group->vertices, group->count, v); /* sorted */
    return lo < group->count && group->vertices[lo] == v ? group->weights[lo] : 0.0f;
}

/* Position i of a strided float buffer. */
static inline const float *fm__at(const float *base, uint32_t stride, uint32_t i)
{
    return (const float *)(const void *)((const unsigned char *)base + (size_t)i * stride);
}
static inline float *fm__at_mut(float *base, uint32_t stride, uint32_t i)
{
    return (float *)(void *)((unsigned char *)base + (size_t)i * stride);
}

#endif
