/* fm-demo: the built-in face, or your own mesh, as a shaded (or wire-frame) animation.
 *
 * Creates the ready face (the built-in face with its default rig and expressions, in one
 * call), or with --mesh and --landmarks loads an OBJ file, prepares it (opens a mouth and eyes
 * closed by geometry) and rigs it from its landmarks; then moves the face through a sequence of
 * expressions with smooth transitions, and draws every frame seen from the front and from
 * three-quarters along the face's own axes: shaded by the software renderer (render.c, shared
 * with fm-say), or with --wire as a wire frame (face_view.c). Writes an animated GIF, one PNG
 * key frame per expression and landmarks.png (the rest pose as a wire frame with the landmarks
 * as red dots), with no library but libfacemuscle, and prints what it wrote.
 *
 * usage: fm-demo [options] [output-folder]
 *   -o DIR            output folder (default: fm-demo-out)
 *   --size WxH        frame size in pixels (default: 640x360)
 *   --fps N           frames per second (default: 25)
 *   --expressions L   comma-separated sequence (default:
 *                     neutral,smile,surprise,horror,frown,kiss,neutral)
 *   --detail N        detail of the built-in face, 1..3 (default: 2)
 *   --mesh FILE       your own face mesh, a Wavefront OBJ file
 *   --landmarks L     its landmarks: a landmarks JSON file, or "mediapipe" for a MediaPipe
 *                     Face Mesh
 *   --wire            wire frames instead of shaded pictures
 *   --no-idle         no idle motion (blinks, glances, breath) under the expressions */
#include <facemuscle/facemuscle.h>

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "canvas.h"
#include "face_view.h"
#include "image_write.h"
#include "own_mesh.h"
#include "render.h"

#define MAX_STEPS 32
#define HOLD_SECONDS 0.6
#define BLEND_SECONDS 0.8

typedef struct options {
    const char *folder;
    int width, height, fps;
    uint32_t detail;
    const char *mesh, *landmarks;
    int wire, idle;
    char list[512];
    const char *steps[MAX_STEPS];
    int step_count;
} options;

static const char HELP[] =
    "usage: fm-demo [options] [output-folder]\n"
    "Animates the built-in face through a sequence of expressions and writes fm-demo.gif and\n"
    "one PNG key frame per expression (front and three-quarter views, shaded).\n"
    "  -o DIR            output folder (default: fm-demo-out)\n"
    "  --size WxH        frame size in pixels, each 64..4096 (default: 640x360)\n"
    "  --fps N           frames per second, 1..100 (default: 25)\n"
    "  --expressions L   comma-separated expressions, at most 32 (default:\n"
    "                    neutral,smile,surprise,horror,frown,kiss,neutral)\n"
    "  --detail N        detail of the built-in face, 1..3 (default: 2)\n"
    "  --mesh FILE       your own face mesh (Wavefront OBJ) instead of the built-in face\n"
    "  --landmarks L     its landmarks: a JSON file {\"landmarks\": {\"name\": vertex, ...}}\n"
    "                    or \"mediapipe\" for a MediaPipe Face Mesh (468 or 478 vertices)\n"
    "  --wire            wire frames instead of shaded pictures\n"
    "  --no-idle         no idle motion (blinks, glances, breath; seed 1) under the expressions\n";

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
    o->mesh = o->landmarks = NULL;
    o->wire = 0;
    o->idle = 1;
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
        if (strcmp(a, "--wire") == 0) {
            o->wire = 1;
            continue;
        }
        if (strcmp(a, "--no-idle") == 0) {
            o->idle = 0;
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
        } else if (strcmp(a, "--mesh") == 0) {
            o->mesh = value;
        } else if (strcmp(a, "--landmarks") == 0) {
            o->landmarks = value;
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
    if ((o->mesh != NULL) != (o->landmarks != NULL))
        return usage("--mesh and --landmarks go together");
    return 0;
}

/* Sets the face to the blend of expressions a and b at t in [0, 1] (eased), with the idle
 * motion at `seconds` when there is one (NULL: none). */
static int pose(fm_face *face, const char *a, const char *b, double t, const fm_idle *idle,
                double seconds)
{
    double s = t * t * (3.0 - 2.0 * t);
    fm_error err;
    fm_face_reset(face);
    if (fm_face_set_expression(face, a, (float)(1.0 - s), &err) != FM_OK ||
        (strcmp(a, b) != 0 && fm_face_set_expression(face, b, (float)s, &err) != FM_OK) ||
        (idle && fm_face_set_idle(face, idle, seconds, &err) != FM_OK)) {
        fprintf(stderr, "fm-demo: %s\n", err.message);
        return -1;
    }
    return 0;
}

/* landmarks.png: the rest pose with the face's landmarks as red dots, to check them by eye. */
static int write_landmarks(const options *o, fm_face *face, face_view *view, canvas *c,
                           float *positions, const unsigned char *palette)
{
    fm_face_info info = {.struct_size = sizeof info};
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_mesh_info mi = {.struct_size = sizeof mi};
    fm_face_get_info(face, &info);
    fm_rig_get_info(info.rig, &ri);
    fm_mesh_get_info(ri.mesh, &mi);
    uint32_t *marks = malloc(sizeof *marks * (mi.landmark_count ? mi.landmark_count : 1));
    if (!marks) {
        fprintf(stderr, "fm-demo: out of memory\n");
        return 1;
    }
    for (uint32_t k = 0; k < mi.landmark_count; k++) {
        fm_landmark_desc l;
        fm_mesh_get_landmark(ri.mesh, k, &l);
        marks[k] = l.vertex;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/landmarks.png", o->folder);
    fm_face_reset(face);
    int status = fm_face_evaluate(face, positions, 12) != FM_OK ||
                 face_view_draw(view, c, positions) ||
                 face_view_mark(view, c, positions, marks, mi.landmark_count, CANVAS_INK_RED) ||
                 png_write(path, c, palette);
    free(marks);
    if (status)
        fprintf(stderr, "fm-demo: cannot write %s\n", path);
    else
        printf("wrote %s (%u landmarks)\n", path, (unsigned)mi.landmark_count);
    return status;
}

/* Where frames are drawn: a wire-frame canvas, or the renderer's RGB image. */
typedef struct pictures {
    int wire;
    face_view view; /* always: landmarks.png is a wire frame */
    canvas c;
    renderer *shaded;
    render_image image;
    unsigned char palette[768];
} pictures;

static void pictures_free(pictures *p)
{
    canvas_free(&p->c);
    face_view_free(&p->view);
    renderer_destroy(p->shaded);
    render_image_free(&p->image);
}

/* Draws the face posed at positions (with normals, for the shaded pictures). */
static void pictures_draw(pictures *p, const float *positions, const float *normals)
{
    if (p->wire)
        face_view_draw(&p->view, &p->c, positions);
    else
        renderer_draw(p->shaded, &p->image, positions, normals);
}

static int pictures_png(const pictures *p, const char *path)
{
    return p->wire ? png_write(path, &p->c, p->palette)
                   : png_write_rgb(path, p->image.width, p->image.height, p->image.rgb);
}

static int run(const options *o, fm_face *face, const fm_rig *rig, uint32_t vertex_count)
{
    fm_rig_info ri = {.struct_size = sizeof ri};
    fm_rig_report report = {.struct_size = sizeof report};
    fm_rig_get_info(rig, &ri);
    fm_rig_get_report(rig, &report);
    const fm_mesh *mesh = ri.mesh;
    char path[4096];
    pictures pic;
    memset(&pic, 0, sizeof pic);
    pic.wire = o->wire;
    canvas_palette(pic.palette);
    float *positions = malloc((size_t)vertex_count * 3 * sizeof(float));
    float *normals = malloc((size_t)vertex_count * 3 * sizeof(float));
    int have_axes = report.scale > 0.0f;
    fm_idle *idle = NULL;
    if (o->idle) {
        fm_idle_desc id;
        fm_idle_desc_default(&id);
        id.seed = 1;
        fm_error err;
        if (fm_idle_create(rig, &id, &idle, &err) != FM_OK) {
            fprintf(stderr, "fm-demo: %s\n", err.message);
            free(positions);
            free(normals);
            return 1;
        }
    }
    if (!positions || !normals || face_view_init(&pic.view, mesh, o->width, o->height) != 0 ||
        (have_axes && face_view_set_axes(&pic.view, report.left, report.up, report.forward) != 0) ||
        canvas_init(&pic.c, o->width, o->height) != 0 ||
        (!o->wire &&
         (!(pic.shaded = renderer_create(mesh, o->width, o->height)) ||
          (have_axes && renderer_set_axes(pic.shaded, report.left, report.up, report.forward)) ||
          render_image_init(&pic.image, o->width, o->height) != 0))) {
        free(positions);
        free(normals);
        pictures_free(&pic);
        fm_idle_destroy(idle);
        fprintf(stderr, "fm-demo: cannot allocate a %dx%d frame\n", o->width, o->height);
        return 1;
    }
    if (write_landmarks(o, face, &pic.view, &pic.c, positions, pic.palette) != 0) {
        pictures_free(&pic);
        free(positions);
        free(normals);
        fm_idle_destroy(idle);
        return 1;
    }
    snprintf(path, sizeof path, "%s/fm-demo.gif", o->folder);
    gif_writer *gif = o->wire ? gif_open(path, o->width, o->height, pic.palette, 1)
                              : gif_open_rgb(path, o->width, o->height, 1);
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
            if (pose(face, now, next, t, idle, (double)frames / o->fps) != 0 ||
                fm_face_evaluate_normals(face, positions, 12, normals, 12) != FM_OK) {
                status = 1;
                break;
            }
            pictures_draw(&pic, positions, normals);
            if ((o->wire ? gif_add_frame(gif, &pic.c, delay)
                         : gif_add_frame_rgb(gif, pic.image.rgb, delay)) != 0) {
                fprintf(stderr, "fm-demo: writing a frame of the GIF failed\n");
                status = 1;
            }
            frames++;
            if (i == 0) { /* the expression at full intensity: a key frame */
                char key[4096];
                snprintf(key, sizeof key, "%s/key-%02d-%s.png", o->folder, step + 1, now);
                if (pictures_png(&pic, key) != 0) {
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
    pictures_free(&pic);
    free(positions);
    free(normals);
    fm_face_reset(face); /* the face referenced the generator */
    fm_idle_destroy(idle);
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
    fm_face_desc fd;
    fm_face_desc_default(&fd); /* no rig: the face builds and owns the default one */
    fd.detail = o.detail;
    fm_rig *own_rig = NULL;
    fm_expressions *own_expressions = NULL;
    if (o.mesh) {
        if (own_mesh_rig("fm-demo", o.mesh, o.landmarks, &own_rig, &own_expressions, NULL) != 0)
            return 1;
        fd.rig = own_rig;
        fd.expressions = own_expressions;
    }
    fm_face *face;
    if (fm_face_create(&fd, &face, &err) != FM_OK) {
        fprintf(stderr, "fm-demo: %s\n", err.message);
        fm_expressions_destroy(own_expressions);
        fm_rig_destroy(own_rig);
        return 1;
    }
    fm_face_info info = {.struct_size = sizeof info};
    fm_face_get_info(face, &info);
    for (int i = 0; i < o.step_count; i++) {
        uint32_t index;
        if (fm_expressions_find(info.expressions, o.steps[i], &index) != FM_OK) {
            fprintf(stderr,
                    "fm-demo: no expression named '%s'; the built-in ones are:", o.steps[i]);
            for (uint32_t k = 0; k < info.expression_count; k++) {
                fm_expression_desc d;
                fm_expression_desc_default(&d);
                fm_expressions_get(info.expressions, k, &d);
                fprintf(stderr, " %s", d.name);
            }
            fprintf(stderr, "\n");
            status = 2;
            goto done;
        }
    }
    status = run(&o, face, info.rig, info.vertex_count);
done:
    fm_face_destroy(face); /* and with it the rig and expressions it built, if it built them */
    fm_expressions_destroy(own_expressions);
    fm_rig_destroy(own_rig);
    return status;
}
