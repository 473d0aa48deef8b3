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
    float *corner_uvs; /* 2 per corner, or NULL */
    uint32_t group_count;
    fm__group *groups;
    uint32_t landmark_count;
    fm__landmark *landmarks;
    float bounds_min[3];
    float bounds_max[3];
};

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
