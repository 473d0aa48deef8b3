/* Shaded views of a posed face mesh, for the examples: a small software renderer with no
 * dependency. Polygons (n-gons as fans) are rasterised into a depth buffer at 2 x 2 samples per
 * pixel; each sample is lit per pixel from the interpolated vertex normals (a key light, a fill
 * light and ambient: Lambert plus a soft specular, in linear light) and the samples of a pixel
 * are averaged and written sRGB-encoded, so edges are anti-aliased. The background is a neutral
 * vertical gradient.
 *
 * Every polygon is drawn, both sides: one seen from its back (the inside of the mouth, the
 * inside of a mask seen past its edge) is lit with its normals turned toward the viewer, so no
 * hole opens where a mesh's inside shows; the depth buffer hides what lies behind.
 *
 * Materials come from the mesh's vertex groups: skin, lips_upper/lips_lower (darker, redder),
 * brow_l/brow_r (brown, painted on the skin by the group's weights), eyeball_l/eyeball_r (white
 * sclera, iris and pupil, placed by each eyeball vertex's angle at rest from the eyeball's front,
 * so they turn with the eyeball), teeth_upper/teeth_lower (ivory), tongue, mouth_cavity (dark
 * red, darker deeper in) and head_back. A mesh without those groups is all skin. The skin has a
 * subtle procedural texture fixed to the rest positions, so it moves with the skin.
 *
 * A frame shows the face from the front in its left half and from three-quarters (turned about
 * 35 degrees) in its right half, as face_view.h draws wire frames. Nothing prints or exits:
 * failure is the return value. */
#ifndef RENDER_H
#define RENDER_H

#include <facemuscle/facemuscle.h>

#define RENDER_MAX_SIZE 8192

/* An 8-bit RGB image, row-major, 3 bytes a pixel, no padding. */
typedef struct render_image {
    int width, height;
    unsigned char *rgb;
} render_image;

/* Allocates a width x height image (1..RENDER_MAX_SIZE each), black. Returns 0, or -1 (then
 * *image is zeroed and needs no render_image_free). */
int render_image_init(render_image *image, int width, int height);

/* Frees the pixels and zeroes *image; safe on a zeroed image, NULL, or twice. */
void render_image_free(render_image *image);

typedef struct renderer renderer;

/* Prepares drawing posed forms of `mesh` (referenced: it must outlive the renderer) into
 * width x height images: triangulates the polygons, gives every vertex its material from the
 * mesh's groups, fits the eyeballs' spheres, and frames the rest pose along the mesh's x (left),
 * y (up) and z (forward) axes, with a perspective camera of 20 degrees' vertical field of view.
 * Returns NULL on bad arguments (no mesh, no polygons, a size outside 1..RENDER_MAX_SIZE, a
 * flat rest pose) or out of memory. */
renderer *renderer_create(const fm_mesh *mesh, int width, int height);

void renderer_destroy(renderer *r);

/* Sees the face along its own axes (fm_rig_report's left, up and forward unit vectors), so a
 * mesh in any orientation and unit is seen from its front, and frames it again. Returns 0, or
 * -1 on bad arguments (NULL, axes not of unit length within 1%) with the renderer unchanged. */
int renderer_set_axes(renderer *r, const float left[3], const float up[3], const float forward[3]);

/* The camera: field_of_view_degrees in (0, 120) is a perspective camera with that vertical
 * field of view, 0 an orthographic one; either way the face is framed the same size. Returns 0,
 * or -1 on a bad value (the renderer unchanged). */
int renderer_set_camera(renderer *r, float field_of_view_degrees);

/* Draws the mesh posed at `positions` with unit `normals` (x, y, z floats packed, one triple
 * per vertex each: fm_face_evaluate_normals gives both) into the image, which must be of the
 * renderer's size: the front view in the left half, the three-quarter view in the right half.
 * Returns 0, or -1 with nothing drawn on bad arguments. Allocates: never. */
int renderer_draw(renderer *r, render_image *image, const float *positions, const float *normals);

/* Where the posed point `point` (in the mesh's frame) lands in the image, in pixels (x right,
 * y down; pixel (i, j) covers [i, i + 1] x [j, j + 1]): view 0 is the front, 1 the
 * three-quarter view. Returns 0, or -1 on bad arguments or a point behind the camera. */
int renderer_project(const renderer *r, int view, const float point[3], float out_xy[2]);

#endif
