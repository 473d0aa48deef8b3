/* Wire-frame views of a posed face mesh, for the examples: the posed vertices are projected
 * orthographically into a view, the polygons that face the viewer fill a depth buffer, and the
 * edges are drawn where nothing lies in front of them. A frame shows the face from the front on
 * its left half and from three-quarters (turned about 35 degrees) on its right half. Lips are
 * drawn orange, eyeballs cyan, brows red and the rest white (canvas inks).
 *
 * Nothing prints or exits: failure is the return value. */
#ifndef FACE_VIEW_H
#define FACE_VIEW_H

#include <facemuscle/facemuscle.h>

#include "canvas.h"

typedef struct face_view {
    const fm_mesh *mesh;           /* referenced: must outlive the view */
    uint32_t vertices;             /* the mesh's vertex count */
    uint32_t polygons;             /* the mesh's polygon count */
    const uint32_t *indices;       /* fm_mesh_info's arrays, pointing into the mesh: polygon p */
    const uint32_t *polygon_first; /* has the corners [polygon_first[p], polygon_first[p + 1]) */
    int width, height;             /* the canvas size the view draws into */
    unsigned char *vertex_ink;     /* ink per vertex: skin, lips, eyes, brows */
    float *screen;                 /* the frame projected into the view being drawn, xyz packed */
    float *depth;                  /* width * height, larger is nearer */
    float centre[3], scale;        /* the rest pose's box centre; pixels per mesh unit */
    float axis[3][3];              /* the face's right-to-left, up and forward directions */
    float slack;                   /* depth, mesh units: an edge on the surface is not hidden */
    int clockwise;                 /* the mesh's polygons turn clockwise seen from the front */
} face_view;

/* Prepares drawing posed forms of `mesh` into width x height canvases (1..CANVAS_MAX_SIZE each):
 * colours the vertices by the mesh's groups (lips_upper, lips_lower, eyeball_l/_r, brow_l/_r;
 * absent groups stay white) and fits the face's rest height, with room for an open jaw, into the
 * frame (80% of its height, or 40% of its width per view). Returns 0, or -1 on bad arguments or
 * out of memory (then *v is zeroed and needs no face_view_free). */
int face_view_init(face_view *v, const fm_mesh *mesh, int width, int height);

/* Sees the face along its own axes (fm_rig_report's left, up and forward unit vectors) instead
 * of the mesh's x, y and z, so that a mesh in any orientation and unit is drawn from its front,
 * and fits it again. Returns 0, or -1 on bad arguments (the view is then unchanged). */
int face_view_set_axes(face_view *v, const float left[3], const float up[3],
                       const float forward[3]);

/* Frees what the view holds and zeroes *v; safe on a zeroed view, NULL, or twice. */
void face_view_free(face_view *v);

/* Clears the canvas and draws the mesh posed at `positions` (x, y, z floats packed, one triple
 * per vertex of the mesh) from the front in the left half and from three-quarters in the right
 * half. Returns 0, or -1 with nothing drawn when an argument is NULL or the canvas is not of the
 * view's size. */
int face_view_draw(face_view *v, canvas *c, const float *positions);

/* After face_view_draw with the same positions: a dot of `ink` at each of the `count` vertices
 * in both views, over the wire frame where nothing lies in front of it. Returns 0, or -1 on bad
 * arguments (a vertex out of range). */
int face_view_mark(face_view *v, canvas *c, const float *positions, const uint32_t *vertices,
                   uint32_t count, int ink);

#endif
