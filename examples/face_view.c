/* Wire-frame views of a posed face mesh (see face_view.h): orthographic projection, hidden-line
 * removal with a depth buffer, front and three-quarter views side by side. */
#include "face_view.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define THREE_QUARTER_YAW 0.62 /* radians: about 35 degrees */
#define MAX_CORNERS 16
#define DEPTH_SLACK 0.006 /* of the face's height: an edge on the surface must not hide itself */

/* Lips orange, eyeballs cyan, brows red, the rest white. */
static void colour_vertices(face_view *v)
{
    static const struct {
        const char *group;
        int ink;
    } inks[] = {{"lips_upper", CANVAS_INK_ORANGE}, {"lips_lower", CANVAS_INK_ORANGE},
                {"eyeball_l", CANVAS_INK_CYAN},    {"eyeball_r", CANVAS_INK_CYAN},
                {"brow_l", CANVAS_INK_RED},        {"brow_r", CANVAS_INK_RED}};
    memset(v->vertex_ink, CANVAS_INK_WHITE, v->vertices);
    for (size_t i = 0; i < sizeof inks / sizeof inks[0]; i++) {
        uint32_t g;
        fm_vertex_group_desc group;
        if (fm_mesh_find_group(v->mesh, inks[i].group, &g) != FM_OK ||
            fm_mesh_get_group(v->mesh, g, &group) != FM_OK)
            continue;
        for (uint32_t k = 0; k < group.count; k++)
            v->vertex_ink[group.vertices[k]] = (unsigned char)inks[i].ink;
    }
}

int face_view_init(face_view *v, const fm_mesh *mesh, int width, int height)
{
    if (!v)
        return -1;
    memset(v, 0, sizeof *v);
    fm_mesh_info info = {.struct_size = sizeof info};
    if (!mesh || width < 1 || height < 1 || width > CANVAS_MAX_SIZE || height > CANVAS_MAX_SIZE ||
        fm_mesh_get_info(mesh, &info) != FM_OK)
        return -1;
    v->mesh = mesh;
    v->vertices = info.vertex_count;
    v->polygons = info.polygon_count;
    v->indices = info.indices;
    v->polygon_first = info.polygon_first;
    v->width = width;
    v->height = height;
    v->vertex_ink = malloc(v->vertices ? v->vertices : 1);
    v->screen = malloc((size_t)v->vertices * 3 * sizeof(float) + 1);
    v->depth = malloc((size_t)width * height * sizeof(float));
    if (!v->vertex_ink || !v->screen || !v->depth) {
        face_view_free(v);
        return -1;
    }
    colour_vertices(v);
    static const float x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 1};
    if (face_view_set_axes(v, x, y, z) != 0) {
        face_view_free(v);
        return -1;
    }
    return 0;
}

static double dot3(const float *a, const float *b)
{
    return (double)a[0] * b[0] + (double)a[1] * b[1] + (double)a[2] * b[2];
}

static void project(const face_view *v, const float *positions, double yaw, int x0, int w,
                    int h);
static double screen_area(float (*q)[3], uint32_t n);

int face_view_set_axes(face_view *v, const float left[3], const float up[3],
                       const float forward[3])
{
    if (!v || !v->mesh || !left || !up || !forward)
        return -1;
    float *rest = malloc((size_t)v->vertices * 3 * sizeof(float) + 1);
    if (!rest || fm_mesh_get_positions(v->mesh, rest, 12) != FM_OK) {
        free(rest);
        return -1;
    }
    /* The rest pose's box along the axes; its centre back in mesh coordinates. */
    const float *axes[3] = {left, up, forward};
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (uint32_t i = 0; i < v->vertices; i++)
        for (int k = 0; k < 3; k++) {
            double t = dot3(rest + 3 * (size_t)i, axes[k]);
            lo[k] = t < lo[k] ? t : lo[k];
            hi[k] = t > hi[k] ? t : hi[k];
        }
    if (v->vertices == 0 || !(hi[0] > lo[0]) || !(hi[1] > lo[1])) {
        free(rest);
        return -1;
    }
    for (int i = 0; i < 3; i++) {
        v->centre[i] = 0.0f;
        for (int k = 0; k < 3; k++)
            v->centre[i] += (float)(0.5 * (lo[k] + hi[k]) * axes[k][i]);
        for (int k = 0; k < 3; k++)
            v->axis[k][i] = axes[k][i];
    }
    /* Fit the face's height, with room for an open jaw, into the frame. */
    double fit_h = 0.80 * v->height / (hi[1] - lo[1]), fit_w = 0.40 * v->width / (hi[0] - lo[0]);
    v->scale = (float)(fit_h < fit_w ? fit_h : fit_w);
    v->slack = (float)(DEPTH_SLACK * (hi[1] - lo[1]));
    /* The winding: meshes come both ways (OBJ files do not say). Seen from the front at rest,
     * most of a face's area turns one way; that way faces the viewer. */
    v->clockwise = 0;
    if (fm_mesh_get_positions(v->mesh, rest, 12) == FM_OK) {
        project(v, rest, 0.0, 0, v->width, v->height);
        double sum = 0.0;
        float q[MAX_CORNERS][3];
        for (uint32_t f = 0; f < v->polygons; f++) {
            uint32_t first = v->polygon_first[f], n = v->polygon_first[f + 1] - first;
            if (n > MAX_CORNERS)
                continue;
            for (uint32_t k = 0; k < n; k++)
                memcpy(q[k], v->screen + 3 * v->indices[first + k], sizeof q[k]);
            sum += screen_area(q, n);
        }
        v->clockwise = sum > 0.0;
    }
    free(rest);
    return 0;
}

void face_view_free(face_view *v)
{
    if (!v)
        return;
    free(v->vertex_ink);
    free(v->screen);
    free(v->depth);
    memset(v, 0, sizeof *v);
}

/* Orthographic projection of the frame into one view, every vertex once: turned by yaw about
 * the vertical axis, fitted into the view's box; screen z is depth (larger is nearer). */
static void project(const face_view *v, const float *positions, double yaw, int x0, int w, int h)
{
    double c = cos(yaw), sn = sin(yaw);
    for (uint32_t i = 0; i < v->vertices; i++) {
        const float *p = positions + 3 * i;
        float *q = v->screen + 3 * i;
        const float d[3] = {p[0] - v->centre[0], p[1] - v->centre[1], p[2] - v->centre[2]};
        double x = dot3(d, v->axis[0]), y = dot3(d, v->axis[1]), z = dot3(d, v->axis[2]);
        q[0] = (float)(x0 + 0.5 * w + (x * c + z * sn) * v->scale);
        q[1] = (float)(0.5 * h - y * v->scale);
        q[2] = (float)(-x * sn + z * c);
    }
}

/* Rasterises the triangle's depth into the view's depth buffer (larger is nearer). */
static void fill_depth(float *depth, int width, int height, const float a[3], const float b[3],
                       const float c[3])
{
    double det = (double)(b[0] - a[0]) * (c[1] - a[1]) - (double)(c[0] - a[0]) * (b[1] - a[1]);
    if (fabs(det) < 1e-9)
        return;
    int x0 = (int)floor(fmin(a[0], fmin(b[0], c[0]))), x1 = (int)ceil(fmax(a[0], fmax(b[0], c[0])));
    int y0 = (int)floor(fmin(a[1], fmin(b[1], c[1]))), y1 = (int)ceil(fmax(a[1], fmax(b[1], c[1])));
    x0 = x0 < 0 ? 0 : x0;
    y0 = y0 < 0 ? 0 : y0;
    x1 = x1 > width - 1 ? width - 1 : x1;
    y1 = y1 > height - 1 ? height - 1 : y1;
    for (int y = y0; y <= y1; y++)
        for (int x = x0; x <= x1; x++) {
            double px = x + 0.5, py = y + 0.5;
            double u = ((px - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (py - a[1])) / det;
            double v = ((b[0] - a[0]) * (py - a[1]) - (px - a[0]) * (b[1] - a[1])) / det;
            if (u < 0.0 || v < 0.0 || u + v > 1.0)
                continue;
            float z = (float)(a[2] + u * (b[2] - a[2]) + v * (c[2] - a[2]));
            if (z > depth[(size_t)y * width + x])
                depth[(size_t)y * width + x] = z;
        }
}

/* The polygon's signed area in screen space (y down): negative when it turns counter-clockwise
 * as seen, that is faces the viewer for a mesh wound counter-clockwise. */
static double screen_area(float (*q)[3], uint32_t n)
{
    double area = 0.0;
    for (uint32_t k = 0; k < n; k++) {
        const float *a = q[k], *b = q[(k + 1) % n];
        area += (double)a[0] * b[1] - (double)b[0] * a[1];
    }
    return area;
}

/* Whether the polygon faces the viewer, for the mesh's winding. */
static int faces_viewer(const face_view *v, float (*q)[3], uint32_t n)
{
    return v->clockwise ? screen_area(q, n) > 0.0 : screen_area(q, n) < 0.0;
}

/* Draws the mesh's edges in one view with hidden lines removed: the polygons that face the
 * viewer fill a depth buffer first, then (when `edges`) each edge is drawn in short pieces, each
 * only where nothing lies in front of it. */
static void draw_view(canvas *c, const face_view *v, const float *positions, double yaw, int x0,
                      int w, int edges)
{
    const uint32_t *indices = v->indices;
    float *depth = v->depth;
    for (size_t i = 0; i < (size_t)c->width * c->height; i++)
        depth[i] = -HUGE_VALF;
    project(v, positions, yaw, x0, w, c->height);
    float q[MAX_CORNERS][3];
    for (int pass = 0; pass < 1 + (edges != 0); pass++) {
        for (uint32_t f = 0; f < v->polygons; f++) {
            uint32_t first = v->polygon_first[f], n = v->polygon_first[f + 1] - first;
            if (n > MAX_CORNERS)
                continue;
            for (uint32_t k = 0; k < n; k++)
                memcpy(q[k], v->screen + 3 * indices[first + k], sizeof q[k]);
            if (!faces_viewer(v, q, n))
                continue;
            if (pass == 0) {
                for (uint32_t k = 1; k + 1 < n; k++)
                    fill_depth(depth, c->width, c->height, q[0], q[k], q[k + 1]);
                continue;
            }
            for (uint32_t k = 0; k < n; k++) {
                uint32_t va = indices[first + k], vb = indices[first + (k + 1) % n];
                int ink =
                    v->vertex_ink[va] == v->vertex_ink[vb] ? v->vertex_ink[va] : CANVAS_INK_WHITE;
                const float *a = q[k], *b = q[(k + 1) % n];
                double len = hypot(b[0] - a[0], b[1] - a[1]);
                int pieces = (int)ceil(len / 1.5) + 1;
                for (int p = 0; p < pieces; p++) {
                    double t0 = (double)p / pieces, t1 = (double)(p + 1) / pieces;
                    double tm = 0.5 * (t0 + t1);
                    int px = (int)floor(a[0] + tm * (b[0] - a[0]));
                    int py = (int)floor(a[1] + tm * (b[1] - a[1]));
                    if (px < 0 || py < 0 || px >= c->width || py >= c->height)
                        continue;
                    double z = a[2] + tm * (b[2] - a[2]);
                    if (z < depth[(size_t)py * c->width + px] - v->slack)
                        continue;
                    canvas_line(c, (float)(a[0] + t0 * (b[0] - a[0])),
                                (float)(a[1] + t0 * (b[1] - a[1])),
                                (float)(a[0] + t1 * (b[0] - a[0])),
                                (float)(a[1] + t1 * (b[1] - a[1])), ink);
                }
            }
        }
    }
}

int face_view_mark(face_view *v, canvas *c, const float *positions, const uint32_t *vertices,
                   uint32_t count, int ink)
{
    if (!v || !v->mesh || !c || !positions || (!vertices && count) || c->width != v->width ||
        c->height != v->height)
        return -1;
    for (uint32_t k = 0; k < count; k++)
        if (vertices[k] >= v->vertices)
            return -1;
    int half = c->width / 2;
    const double yaws[2] = {0.0, THREE_QUARTER_YAW};
    const int x0[2] = {0, half}, w[2] = {half, c->width - half};
    for (int view = 0; view < 2; view++) {
        /* The view's depth buffer again, then the dots that are not behind the surface. */
        draw_view(c, v, positions, yaws[view], x0[view], w[view], 0);
        for (uint32_t k = 0; k < count; k++) {
            const float *q = v->screen + 3 * (size_t)vertices[k];
            int px = (int)floor(q[0]), py = (int)floor(q[1]);
            if (px < 0 || py < 0 || px >= c->width || py >= c->height ||
                q[2] < v->depth[(size_t)py * c->width + px] - v->slack)
                continue;
            canvas_dot(c, q[0], q[1], 0.006f * (float)c->height + 1.5f, ink);
        }
    }
    return 0;
}

int face_view_draw(face_view *v, canvas *c, const float *positions)
{
    if (!v || !v->mesh || !c || !positions || c->width != v->width || c->height != v->height)
        return -1;
    canvas_clear(c);
    int half = c->width / 2;
    draw_view(c, v, positions, 0.0, 0, half, 1);
    draw_view(c, v, positions, THREE_QUARTER_YAW, half, c->width - half, 1);
    return 0;
}
