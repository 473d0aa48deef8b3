/* Landmarks from three places merged by name: the mesh's own, a landmarks file
 * ({"landmarks": {"name": vertex, ...}}, other members ignored) and the caller's array; a later
 * source replaces an earlier one's entry of the same name. Used wherever a descriptor takes
 * landmarks and landmarks_path. */
#ifndef FM_LANDMARK_FILE_H
#define FM_LANDMARK_FILE_H

#include "alloc.h"
#include "mesh.h"

typedef struct fm__landmark_list {
    fm_landmark_desc *items; /* count landmarks; names inside block */
    uint32_t count;
    void *block;
    size_t block_size;
} fm__landmark_list;

/* Merges into *out (one allocation through a; free with fm__landmark_list_free). path and extra
 * may be NULL. Every vertex is checked against the mesh (FM_ERR_INDEX_RANGE naming the landmark
 * and where it came from); the file's errors are "path:line:column: ..." (FM_ERR_IO,
 * FM_ERR_PARSE). fn names the public function for messages. On failure *out is empty. */
fm_result fm__landmarks_merge(const fm_mesh *mesh, const char *path, const fm_landmark_desc *extra,
                              uint32_t extra_count, const fm_allocator *a, fm__landmark_list *out,
                              fm_error *err, const char *fn);

/* The vertex of `name` in the list: 1 and *vertex, or 0. */
int fm__landmark_list_find(const fm__landmark_list *list, const char *name, uint32_t *vertex);

void fm__landmark_list_free(const fm_allocator *a, fm__landmark_list *list);

#endif
