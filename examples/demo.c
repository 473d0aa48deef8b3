/* fm-demo: the built-in face as a wire-frame animation.
 *
 * Builds the default rig and its expressions, moves the face through a sequence of expressions
 * with smooth transitions, and draws every frame as a wire frame seen from the front and from
 * three-quarters. Writes an animated GIF and one PNG key frame per expression, with no library
 * but libfacemuscle, and prints what it wrote.
 *
 * usage: fm-demo [options] [output-folder]
 *   -o DIR            output folder (default: fm-demo-out)
 *   --size WxH        frame size in pixels (default: 640x360)
 *   --fps N           frames per second (default: 25)
 *   --expressions L   comma-separated sequence (default:
 *                     neutral,smile,surprise,horror,frown,kiss,neutral)
 *   --detail N        detail of the built-in face, 1..3 (default: 2) */
#include <facemuscle/facemuscle.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "canvas.h"
#include "image_write.h"

#define MAX_STEPS 32
#define HOLD_SECONDS 0.6
#define BLEND_SECONDS 0.8
#define THREE_QUARTER_YAW 0.62 /* radians: about 35 degrees */
#define MAX_CORNERS 16
#define DEPTH_SLACK 0.0012f /* metres: an edge on the surface must not hide itself */

typedef struct options {
    const char *folder;
    int width, height, fps;
    uint32_t detail;
    char list[512];
    const char *steps[MAX_STEPS];
    int step_count;
} options;

typedef struct scene {
    const fm_mesh *mesh;
    uint32_t vertices;
    float *positions;          /* the evaluated frame, xyz packed */
    unsigned char *vertex_ink; /* ink per vertex: skin, lips, eyes */
    float *screen;             /* the frame projected into the view being drawn, xyz packed */
    float centre[3], scale;
} scene;

static const char HELP[] =
    "usage: fm-demo [options] [output-folder]\n"
    "Animates the built-in face through a sequence of expressions and writes fm-demo.gif and\n"
    "one PNG key frame per expression (front and three-quarter wire frames).\n"
    "  -o DIR            output folder (default: fm-demo-out)\n"
    "  --size WxH        frame size in pixels, each 64..4096 (default: 640x360)\n"
    "  --fps N           frames per second, 1..100 (default: 25)\n"
    "  --expressions L   comma-separated expressions, at most 32 (default:\n"
    "                    neutral,smile,surprise,horror,frown,kiss,neutral)\n"
    "  --detail N        detail of the built-in face, 1..3 (default: 2)\n";

/* Prints why to stderr with the usage, and gives the exit status for bad usage. */
static int usage(const char *why)
{
    fprintf(stderr, "fm-demo: %s\n%s", why, HELP);
    return 2;
}

static int parse_options(int argc, char **argv, options *o)
{
    o->folder = "fm-demo-out";
    o->width = 640;
    o->height = 360;
    o->fps = 25;
    o->detail = 2;
    snprintf(o->list, sizeof o->list, "neutral,smile,surprise,horror,frown,kiss,neutral");
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "-h") == 0 || strcmp(a, "--help") == 0) {
            fputs(HELP, stdout);
            return -1;
        }
        if (a[0] != '-') {
            o->folder = a;
            continue;
        }
        if (!value)
            return usage("an option needs a value");
        i++;
        char end;
        if (strcmp(a, "-o") == 0) {
            o->folder = value;
        } else if (strcmp(a, "--size") == 0) {
            if (sscanf(value, "%dx%d%c", &o->width, &o->height, &end) != 2 || o->width < 64 ||
                o->height < 64 || o->width > 4096 || o->height > 4096)
                return usage("--size wants WxH, each 64..4096");
        } else if (strcmp(a, "--fps") == 0) {
            if (sscanf(value, "%d%c", &o->fps, &end) != 1 || o->fps < 1 || o->fps > 100)
                return usage("--fps wants 1..100");
        } else if (strcmp(a, "--detail") == 0) {
            if (sscanf(value, "%u%c", &o->detail, &end) != 1 || o->detail < 1 || o->detail > 3)
                return usage("--detail wants 1, 2 or 3");
        } else if (strcmp(a, "--expressions") == 0) {
            if (strlen(value) >= sizeof o->list)
                return usage("--expressions list too long");
            snprintf(o->list, sizeof o->list, "%s", value);
        } else {
            return usage("unknown option");
        }
    }
    o->step_count = 0;
    for (char *t = strtok(o->list, ","); t; t = strtok(NULL, ",")) {
        if (o->step_count == MAX_STEPS)
            return usage("--expressions lists more than 32");
        o->steps[o->step_count++] = t;
    }
    if (o->step_count == 0)
        return usage("--expressions is empty");
    return 0;
}

/* Lips orange, eyeballs cyan, brows red, the rest white. */
static void colour_vertices(scene *s)
{
    static const struct {
        const char *group;
        int ink;
    } inks[] = {{"lips_upper", CANVAS_INK_ORANGE}, {"lips_lower", CANVAS_INK_ORANGE},
                {"eyeball_l", CANVAS_INK_CYAN},    {"eyeball_r", CANVAS_INK_CYAN},
                {"brow_l", CANVAS_INK_RED},        {"brow_r", CANVAS_INK_RED}};
    memset(s->vertex_ink, CANVAS_INK_WHITE, s->vertices);
    for (size_t i = 0; i < sizeof inks / sizeof inks[0]; i++) {
        uint32_t g;
        if (fm_mesh_find_group(s->mesh, inks[i].group, &g) != FM_OK)
            continue;
        const uint32_t *v = fm_mesh_group_vertices(s->mesh, g);
        for (uint32_t k = 0; k < fm_mesh_group_size(s->mesh, g); k++)
            s->vertex_ink[v[k]] = (unsigned char)inks[i].ink;
    }
}

/* Orthographic projection of the frame into one view, every vertex once: turned by yaw about
 * the vertical axis, fitted into the view's box; screen z is depth (larger is nearer). */
static void project(const scene *s, double yaw, int x0, int w, int h)
{
    double c = cos(yaw), sn = sin(yaw);
    for (uint32_t v = 0; v < s->vertices; v++) {
        const float *p = s->positions + 3 * v;
        float *q = s->screen + 3 * v;
        double x = p[0] - s->centre[0], y = p[1] - s->centre[1], z = p[2] - s->centre[2];
        q[0] = (float)(x0 + 0.5 * w + (x * c + z * sn) * s->scale);
        q[1] = (float)(0.5 * h - y * s->scale);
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

/* Whether the polygon faces the viewer: its signed area in screen space (y down). */
static int faces_viewer(float (*q)[3], uint32_t n)
{
    double area = 0.0;
    for (uint32_t k = 0; k < n; k++) {
        const float *a = q[k], *b = q[(k + 1) % n];
        area += (double)a[0] * b[1] - (double)b[0] * a[1];
    }
    return area < 0.0;
}

/* Draws the mesh's edges in one view with hidden lines removed: the polygons that face the
 * viewer fill a depth buffer first, then each edge is drawn in short pieces, each only where
 * nothing lies in front of it. */
static void draw_view(canvas *c, float *depth, const scene *s, double yaw, int x0, int w)
{
    uint32_t polygons = fm_mesh_polygon_count(s->mesh);
    const uint32_t *indices = fm_mesh_indices(s->mesh);
    for (size_t i = 0; i < (size_t)c->width * c->height; i++)
        depth[i] = -HUGE_VALF;
    project(s, yaw, x0, w, c->height);
    float q[MAX_CORNERS][3];
    for (int pass = 0; pass < 2; pass++) {
        for (uint32_t f = 0; f < polygons; f++) {
            uint32_t first, n;
            fm_mesh_get_polygon(s->mesh, f, &first, &n);
            if (n > MAX_CORNERS)
                continue;
            for (uint32_t k = 0; k < n; k++)
                memcpy(q[k], s->screen + 3 * indices[first + k], sizeof q[k]);
            if (!faces_viewer(q, n))
                continue;
            if (pass == 0) {
                for (uint32_t k = 1; k + 1 < n; k++)
                    fill_depth(depth, c->width, c->height, q[0], q[k], q[k + 1]);
                continue;
            }
            for (uint32_t k = 0; k < n; k++) {
                uint32_t va = indices[first + k], vb = indices[first + (k + 1) % n];
                int ink =
                    s->vertex_ink[va] == s->vertex_ink[vb] ? s->vertex_ink[va] : CANVAS_INK_WHITE;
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
                    if (z < depth[(size_t)py * c->width + px] - DEPTH_SLACK)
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

static void draw_frame(canvas *c, float *depth, const scene *s)
{
    canvas_clear(c);
    int half = c->width / 2;
    draw_view(c, depth, s, 0.0, 0, half);
    draw_view(c, depth, s, THREE_QUARTER_YAW, half, c->width - half);
}

/* Sets the face to the blend of expressions a and b at t in [0, 1] (eased). */
static int pose(fm_face *face, const char *a, const char *b, double t)
{
    double s = t * t * (3.0 - 2.0 * t);
    fm_error err;
    fm_face_reset(face);
    if (fm_face_set_expression(face, a, (float)(1.0 - s), &err) != FM_OK ||
        (strcmp(a, b) != 0 && fm_face_set_expression(face, b, (float)s, &err) != FM_OK)) {
        fprintf(stderr, "fm-demo: %s\n", err.message);
        return -1;
    }
    return 0;
}

static int run(const options *o, fm_face *face, scene *s)
{
    char path[4096];
    canvas c;
    unsigned char palette[768];
    canvas_palette(palette);
    float *depth = malloc((size_t)o->width * o->height * sizeof(float));
    if (!depth || canvas_init(&c, o->width, o->height) != 0) {
        free(depth);
        fprintf(stderr, "fm-demo: cannot allocate a %dx%d frame\n", o->width, o->height);
        return 1;
    }
    snprintf(path, sizeof path, "%s/fm-demo.gif", o->folder);
    gif_writer *gif = gif_open(path, o->width, o->height, palette, 1);
    int delay = (int)lround(100.0 / o->fps), frames = 0, status = 0;
    int hold = (int)lround(HOLD_SECONDS * o->fps), blend = (int)lround(BLEND_SECONDS * o->fps);
    if (!gif) {
        fprintf(stderr, "fm-demo: cannot write %s\n", path);
        status = 1;
    }
    for (int step = 0; step < o->step_count && status == 0; step++) {
        const char *now = o->steps[step];
        const char *next = step + 1 < o->step_count ? o->steps[step + 1] : now;
        int count = hold + (step + 1 < o->step_count ? blend : 0);
        for (int i = 0; i < count && status == 0; i++) {
            double t = i < hold ? 0.0 : (double)(i - hold + 1) / blend;
            if (pose(face, now, next, t) != 0 ||
                fm_face_evaluate(face, s->positions, 12) != FM_OK) {
                status = 1;
                break;
            }
            draw_frame(&c, depth, s);
            if (gif_add_frame(gif, &c, delay) != 0) {
                fprintf(stderr, "fm-demo: writing a frame of the GIF failed\n");
                status = 1;
            }
            frames++;
            if (i == 0) { /* the expression at full intensity: a key frame */
                char key[4096];
                snprintf(key, sizeof key, "%s/key-%02d-%s.png", o->folder, step + 1, now);
                if (png_write(key, &c, palette) != 0) {
                    fprintf(stderr, "fm-demo: cannot write %s\n", key);
                    status = 1;
                } else {
                    printf("wrote %s\n", key);
                }
            }
        }
    }
    if (gif && gif_close(gif) != 0 && status == 0) {
        fprintf(stderr, "fm-demo: cannot finish %s\n", path);
        status = 1;
    } else if (status == 0) {
        printf("wrote %s (%d frames, %dx%d, %d fps)\n", path, frames, o->width, o->height, o->fps);
    }
    canvas_free(&c);
    free(depth);
    return status;
}

int main(int argc, char **argv)
{
    options o;
    int status = parse_options(argc, argv, &o);
    if (status != 0)
        return status < 0 ? 0 : status; /* -1: help was asked for and printed */
    if (mkdir(o.folder, 0777) != 0 && errno != EEXIST) {
        fprintf(stderr, "fm-demo: cannot create %s: %s\n", o.folder, strerror(errno));
        return 1;
    }
    fm_error err;
    fm_default_rig_desc rd;
    fm_default_rig_desc_default(&rd);
    rd.detail = o.detail;
    fm_rig *rig = NULL;
    fm_expressions *expressions = NULL;
    fm_face *face = NULL;
    scene s;
    memset(&s, 0, sizeof s);
    if (fm_rig_create_default(&rd, &rig, &err) != FM_OK ||
        fm_expressions_create_default(rig, NULL, &expressions, &err) != FM_OK ||
        fm_face_create(rig, expressions, NULL, &face, &err) != FM_OK) {
        fprintf(stderr, "fm-demo: %s\n", err.message);
        status = 1;
        goto done;
    }
    for (int i = 0; i < o.step_count; i++) {
        uint32_t index;
        if (fm_expressions_find(expressions, o.steps[i], &index) != FM_OK) {
            fprintf(stderr,
                    "fm-demo: no expression named '%s'; the built-in ones are:", o.steps[i]);
            for (uint32_t k = 0; k < fm_expressions_count(expressions); k++) {
                fm_expression_desc d;
                fm_expressions_get(expressions, k, &d);
                fprintf(stderr, " %s", d.name);
            }
            fprintf(stderr, "\n");
            status = 2;
            goto done;
        }
    }
    s.mesh = fm_rig_mesh(rig);
    s.vertices = fm_mesh_vertex_count(s.mesh);
    s.positions = malloc((size_t)s.vertices * 3 * sizeof(float));
    s.vertex_ink = malloc(s.vertices);
    s.screen = malloc((size_t)s.vertices * 3 * sizeof(float));
    if (!s.positions || !s.vertex_ink || !s.screen) {
        fprintf(stderr, "fm-demo: out of memory\n");
        status = 1;
        goto done;
    }
    colour_vertices(&s);
    float lo[3], hi[3];
    fm_mesh_get_bounds(s.mesh, lo, hi);
    for (int i = 0; i < 3; i++)
        s.centre[i] = 0.5f * (lo[i] + hi[i]);
    /* Fit the face's height, with room for an open jaw, into the frame. */
    double fit_h = 0.80 * o.height / (hi[1] - lo[1]), fit_w = 0.40 * o.width / (hi[0] - lo[0]);
    s.scale = (float)(fit_h < fit_w ? fit_h : fit_w);
    status = run(&o, face, &s);
done:
    free(s.positions);
    free(s.vertex_ink);
    free(s.screen);
    fm_face_destroy(face);
    fm_expressions_destroy(expressions);
    fm_rig_destroy(rig);
    return status;
}
