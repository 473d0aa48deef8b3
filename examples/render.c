/* A small software renderer for posed face meshes (see render.h): 2 x 2 samples a pixel, a
 * depth buffer holding which triangle each sample sees and where, then one shading pass that
 * lights what the samples saw and averages them into sRGB pixels. */
#include "render.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define SS 2                   /* samples per pixel along each axis */
#define THREE_QUARTER_YAW 0.62 /* radians: about 35 degrees, as the wire views */
#define NO_TRIANGLE UINT32_MAX
#define RENDER_PI 3.14159265358979323846
#define EYE_DISTANCE_MM 63.0 /* between the eye centres: gives the mesh's millimetre */
#define FACE_HEIGHT_MM 200.0 /* the rest box's height when the mesh has no eye centres */
#define IRIS_RADIUS_MM 5.6
#define PUPIL_RADIUS_MM 2.0
#define GAMMA_LEVELS 4096
#define SEEN_BACK 1   /* a triangle seen from the side its normals turn away from */
#define SEEN_INSIDE 2 /* and that side is the head's inside */

enum { M_SKIN, M_HEAD_BACK, M_BROW, M_LIPS, M_CAVITY, M_TONGUE, M_TEETH, M_EYE, M_COUNT };

/* What a material looks like: albedo in linear light, the specular's strength and sharpness,
 * and how much the skin texture varies its albedo. */
typedef struct surface {
    float albedo[3];
    float specular, shininess, texture;
} surface;

static const surface SURFACES[M_COUNT] = {
    [M_SKIN] = {{0.62f, 0.36f, 0.25f}, 0.07f, 18.0f, 0.10f},
    [M_HEAD_BACK] = {{0.52f, 0.30f, 0.21f}, 0.05f, 14.0f, 0.10f},
    [M_BROW] = {{0.10f, 0.055f, 0.03f}, 0.04f, 10.0f, 0.25f},
    [M_LIPS] = {{0.42f, 0.12f, 0.11f}, 0.16f, 30.0f, 0.05f},
    [M_CAVITY] = {{0.16f, 0.025f, 0.025f}, 0.04f, 20.0f, 0.0f},
    [M_TONGUE] = {{0.50f, 0.13f, 0.13f}, 0.25f, 40.0f, 0.04f},
    [M_TEETH] = {{0.70f, 0.64f, 0.50f}, 0.30f, 50.0f, 0.0f},
    [M_EYE] = {{0.80f, 0.77f, 0.72f}, 0.60f, 90.0f, 0.0f},
};

/* The groups that carry a material, in the order they are applied (a later one wins); blended
 * ones mix into what is there by the group's weights (brows and lips fade into the skin). */
static const struct {
    const char *group;
    int material, blended;
} GROUP_MATERIALS[] = {
    {"head_back", M_HEAD_BACK, 0}, {"brow_l", M_BROW, 1},       {"brow_r", M_BROW, 1},
    {"lips_upper", M_LIPS, 1},     {"lips_lower", M_LIPS, 1},   {"mouth_cavity", M_CAVITY, 0},
    {"tongue", M_TONGUE, 0},       {"teeth_upper", M_TEETH, 0}, {"teeth_lower", M_TEETH, 0},
    {"eyeball_l", M_EYE, 0},       {"eyeball_r", M_EYE, 0},
};

/* Per vertex, what shading interpolates besides position and normal. */
typedef struct look {
    float albedo[3];
    float specular, shininess, texture;
    float occlusion;   /* 1 in the open, toward 0 deep in the mouth */
    float eye;         /* 1 on an eyeball */
    float iris, pupil; /* on an eyeball: their angular radii, radians */
    float eye_dir[3];  /* on an eyeball: the rest direction from its centre, front along +z */
    float rest_mm[3];  /* the rest position along the face's axes, in millimetres: the skin
                         texture's and the painted lips' and brows' coordinates */
    float paint;       /* 1 where lips and brows may be painted (skin-like surfaces) */
} look;

struct renderer {
    const fm_mesh *mesh;
    uint32_t vertices, triangles;
    int width, height;
    uint32_t *corners; /* 3 vertex indices per triangle */
    look *looks;
    float *screen; /* per vertex: x, y in samples, depth key (larger is nearer), 1/w (0: cut) */
    float *view;   /* per vertex: position in view space, x, y, z (toward the viewer) */
    float *normal; /* per vertex: normal in view space */
    unsigned char *flip; /* per triangle, in the view being drawn: SEEN_BACK, SEEN_INSIDE */
    float *depth;        /* per sample */
    uint32_t *hit;       /* per sample: the triangle seen, or NO_TRIANGLE */
    float *bary;         /* per sample: the screen barycentrics of corners 1 and 2 */
    float centre[3], axis[3][3];
    double scale; /* output pixels per mesh unit at the centre's depth */
    double fov;   /* vertical field of view, radians; 0: orthographic */
    double mm;    /* mesh units per millimetre */
    int outward;  /* the mesh's normals point out of the head (its winding) */
    /* Lips and brows painted by shape from the landmarks (rest, along the axes, mm), which
     * grid-like groups would draw as boxes; 0 when the mesh lacks the landmarks. */
    int lips, brows;
    double lip_corner[2][3], lip_mid[2][3]; /* left, right; upper, lower */
    double brow[2][2][3];                   /* left, right; inner, outer */
    unsigned char gamma[GAMMA_LEVELS];
};

/* ---- Small vector helpers ---- */

static double dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double dot3f(const float *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void normalise(double *v)
{
    double n = sqrt(dot3(v, v));
    if (n > 0.0)
        for (int k = 0; k < 3; k++)
            v[k] /= n;
}

static double clamp01(double x) { return x < 0.0 ? 0.0 : x > 1.0 ? 1.0 : x; }

static double smoothstep(double a, double b, double x)
{
    double t = clamp01((x - a) / (b - a));
    return t * t * (3.0 - 2.0 * t);
}

/* ---- Images ---- */

int render_image_init(render_image *image, int width, int height)
{
    if (!image)
        return -1;
    memset(image, 0, sizeof *image);
    if (width < 1 || height < 1 || width > RENDER_MAX_SIZE || height > RENDER_MAX_SIZE)
        return -1;
    image->rgb = calloc((size_t)width * (size_t)height, 3);
    if (!image->rgb)
        return -1;
    image->width = width;
    image->height = height;
    return 0;
}

void render_image_free(render_image *image)
{
    if (!image)
        return;
    free(image->rgb);
    memset(image, 0, sizeof *image);
}

/* ---- Procedural skin texture: value noise on an integer lattice, hashed (deterministic) ---- */

static double lattice(int32_t x, int32_t y, int32_t z)
{
    uint32_t h = (uint32_t)x * 73856093u ^ (uint32_t)y * 19349663u ^ (uint32_t)z * 83492791u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return (double)(h & 0xFFFFu) / 65535.0;
}

/* Smooth noise in [0, 1] at p (lattice spacing 1). */
static double value_noise(const double *p)
{
    double f[3], w[3];
    int32_t i[3];
    for (int k = 0; k < 3; k++) {
        double fl = floor(p[k]);
        i[k] = (int32_t)fl;
        f[k] = p[k] - fl;
        w[k] = f[k] * f[k] * (3.0 - 2.0 * f[k]);
    }
    double sum = 0.0;
    for (int c = 0; c < 8; c++) {
        int dx = c & 1, dy = (c >> 1) & 1, dz = (c >> 2) & 1;
        double weight =
            (dx ? w[0] : 1.0 - w[0]) * (dy ? w[1] : 1.0 - w[1]) * (dz ? w[2] : 1.0 - w[2]);
        sum += weight * lattice(i[0] + dx, i[1] + dy, i[2] + dz);
    }
    return sum;
}

/* ---- Setting up ---- */

/* The least-squares sphere through points: |p|^2 = 2 c.p + k, solved by the normal equations
 * around the centroid. Returns 0 and centre, radius, or -1 when the points are (nearly) flat. */
static int fit_sphere(const float *rest, const uint32_t *vertices, uint32_t count, double centre[3],
                      double *radius)
{
    if (count < 4)
        return -1;
    double mean[3] = {0, 0, 0};
    for (uint32_t i = 0; i < count; i++)
        for (int k = 0; k < 3; k++)
            mean[k] += rest[3 * (size_t)vertices[i] + k] / count;
    double a[4][5];
    memset(a, 0, sizeof a);
    for (uint32_t i = 0; i < count; i++) {
        double p[3], q2;
        for (int k = 0; k < 3; k++)
            p[k] = rest[3 * (size_t)vertices[i] + k] - mean[k];
        q2 = dot3(p, p);
        double row[4] = {2.0 * p[0], 2.0 * p[1], 2.0 * p[2], 1.0};
        for (int r = 0; r < 4; r++) {
            for (int c = 0; c < 4; c++)
                a[r][c] += row[r] * row[c];
            a[r][4] += row[r] * q2;
        }
    }
    /* Gaussian elimination with partial pivoting on the 4 x 5 augmented system. */
    double size = a[3][3]; /* = count: relative threshold for a singular pivot */
    for (int c = 0; c < 4; c++) {
        int pivot = c;
        for (int r = c + 1; r < 4; r++)
            if (fabs(a[r][c]) > fabs(a[pivot][c]))
                pivot = r;
        if (fabs(a[pivot][c]) < 1e-12 * size)
            return -1;
        for (int k = 0; k < 5; k++) {
            double t = a[c][k];
            a[c][k] = a[pivot][k];
            a[pivot][k] = t;
        }
        for (int r = 0; r < 4; r++)
            if (r != c) {
                double m = a[r][c] / a[c][c];
                for (int k = c; k < 5; k++)
                    a[r][k] -= m * a[c][k];
            }
    }
    double x[4];
    for (int k = 0; k < 4; k++)
        x[k] = a[k][4] / a[k][k];
    double r2 = x[3] + x[0] * x[0] + x[1] * x[1] + x[2] * x[2];
    if (!(r2 > 0.0))
        return -1;
    for (int k = 0; k < 3; k++)
        centre[k] = mean[k] + x[k];
    *radius = sqrt(r2);
    return 0;
}

/* Gives the vertices of one eyeball group their direction at rest from the eyeball's centre,
 * in a frame whose +z is the eyeball's front (its eye_centre landmark), and the iris' and
 * pupil's angular radii for the fitted sphere. */
static void prepare_eyeball(renderer *r, const float *rest, const char *group_name,
                            const char *landmark)
{
    uint32_t g, front_vertex;
    fm_vertex_group_desc group;
    if (fm_mesh_find_group(r->mesh, group_name, &g) != FM_OK ||
        fm_mesh_get_group(r->mesh, g, &group) != FM_OK || group.count == 0)
        return;
    double centre[3], radius, extent = 0.0;
    double mean[3] = {0, 0, 0};
    for (uint32_t i = 0; i < group.count; i++)
        for (int k = 0; k < 3; k++)
            mean[k] += rest[3 * (size_t)group.vertices[i] + k] / group.count;
    for (uint32_t i = 0; i < group.count; i++) {
        double d[3];
        for (int k = 0; k < 3; k++)
            d[k] = rest[3 * (size_t)group.vertices[i] + k] - mean[k];
        extent = fmax(extent, sqrt(dot3(d, d)));
    }
    /* A cap too flat to fit (or fitting a sphere far larger than itself): a human eyeball's
     * radius, behind the cap's middle. */
    if (fit_sphere(rest, group.vertices, group.count, centre, &radius) != 0 ||
        radius > 20.0 * extent + 1e-9) {
        radius = 12.0 * r->mm;
        for (int k = 0; k < 3; k++)
            centre[k] = mean[k] - radius * r->axis[2][k];
    }
    double front[3];
    if (fm_mesh_find_landmark(r->mesh, landmark, &front_vertex) == FM_OK &&
        front_vertex < r->vertices) {
        for (int k = 0; k < 3; k++)
            front[k] = rest[3 * (size_t)front_vertex + k] - centre[k];
    } else {
        for (int k = 0; k < 3; k++)
            front[k] = r->axis[2][k];
    }
    normalise(front);
    if (!(dot3(front, front) > 0.5))
        for (int k = 0; k < 3; k++)
            front[k] = r->axis[2][k];
    /* A frame around the front: u along the face's left, made orthogonal; w = front x u. */
    double u[3], w[3], along = dot3f(r->axis[0], front);
    for (int k = 0; k < 3; k++)
        u[k] = r->axis[0][k] - along * front[k];
    normalise(u);
    w[0] = front[1] * u[2] - front[2] * u[1];
    w[1] = front[2] * u[0] - front[0] * u[2];
    w[2] = front[0] * u[1] - front[1] * u[0];
    double radius_mm = radius / r->mm;
    for (uint32_t i = 0; i < group.count; i++) {
        look *l = &r->looks[group.vertices[i]];
        double d[3];
        for (int k = 0; k < 3; k++)
            d[k] = rest[3 * (size_t)group.vertices[i] + k] - centre[k];
        normalise(d);
        l->eye_dir[0] = (float)dot3(d, u);
        l->eye_dir[1] = (float)dot3(d, w);
        l->eye_dir[2] = (float)dot3(d, front);
        l->iris = (float)fmin(1.2, IRIS_RADIUS_MM / radius_mm);
        l->pupil = (float)fmin(0.5, PUPIL_RADIUS_MM / radius_mm);
    }
}

/* The named landmarks' rest positions along the axes, in mm, into out; returns 0 if one is
 * missing. */
static int find_marks(const renderer *r, const float *rest, const char *const *names, int count,
                      double (*out)[3])
{
    for (int i = 0; i < count; i++) {
        uint32_t v;
        if (fm_mesh_find_landmark(r->mesh, names[i], &v) != FM_OK || v >= r->vertices)
            return 0;
        const float *p = rest + 3 * (size_t)v;
        for (int k = 0; k < 3; k++)
            out[i][k] = (p[0] * (double)r->axis[k][0] + p[1] * (double)r->axis[k][1] +
                         p[2] * (double)r->axis[k][2]) /
                        r->mm;
    }
    return 1;
}

/* Every vertex's look from the groups (all skin without them), for the current axes. */
static void prepare_looks(renderer *r, const float *rest)
{
    for (uint32_t i = 0; i < r->vertices; i++) {
        look *l = &r->looks[i];
        memset(l, 0, sizeof *l);
        const surface *s = &SURFACES[M_SKIN];
        memcpy(l->albedo, s->albedo, sizeof l->albedo);
        l->specular = s->specular;
        l->shininess = s->shininess;
        l->texture = s->texture;
        l->occlusion = 1.0f;
        const float *p = rest + 3 * (size_t)i;
        for (int k = 0; k < 3; k++)
            l->rest_mm[k] = (float)((p[0] * (double)r->axis[k][0] + p[1] * (double)r->axis[k][1] +
                                     p[2] * (double)r->axis[k][2]) /
                                    r->mm);
        l->paint = 1.0f;
        /* Larger blotches, reddening a little, vary from vertex to vertex. */
        double blotch[3] = {l->rest_mm[0] / 7.0 + 17.0, l->rest_mm[1] / 7.0, l->rest_mm[2] / 7.0};
        double coarse = l->texture * (value_noise(blotch) - 0.5);
        l->albedo[0] *= (float)(1.0 + 0.5 * coarse);
        l->albedo[1] *= (float)(1.0 - 0.3 * coarse);
        l->albedo[2] *= (float)(1.0 - 0.3 * coarse);
    }
    r->lips =
        find_marks(r, rest, (const char *[]){"mouth_corner_l", "mouth_corner_r"}, 2,
                   r->lip_corner) &&
        find_marks(r, rest, (const char *[]){"lip_upper_mid", "lip_lower_mid"}, 2, r->lip_mid);
    r->brows = find_marks(
        r, rest, (const char *[]){"brow_inner_l", "brow_outer_l", "brow_inner_r", "brow_outer_r"},
        4, r->brow[0]);
    /* How deep behind the lips' front a vertex lies darkens the inside of the mouth. */
    double lip_front = -HUGE_VAL;
    uint32_t lip;
    if (fm_mesh_find_landmark(r->mesh, "lip_upper_mid", &lip) == FM_OK && lip < r->vertices)
        lip_front = dot3f(rest + 3 * (size_t)lip,
                          (const double[3]){r->axis[2][0], r->axis[2][1], r->axis[2][2]});
    for (size_t m = 0; m < sizeof GROUP_MATERIALS / sizeof GROUP_MATERIALS[0]; m++) {
        uint32_t g;
        fm_vertex_group_desc group;
        if (fm_mesh_find_group(r->mesh, GROUP_MATERIALS[m].group, &g) != FM_OK ||
            fm_mesh_get_group(r->mesh, g, &group) != FM_OK)
            continue;
        int material = GROUP_MATERIALS[m].material;
        const surface *s = &SURFACES[material];
        if ((material == M_LIPS && r->lips) || (material == M_BROW && r->brows))
            continue; /* painted by shape instead */
        for (uint32_t k = 0; k < group.count; k++) {
            look *l = &r->looks[group.vertices[k]];
            float t = GROUP_MATERIALS[m].blended && group.weights ? group.weights[k] : 1.0f;
            if (t <= 0.0f)
                continue;
            for (int c = 0; c < 3; c++)
                l->albedo[c] += t * (s->albedo[c] - l->albedo[c]);
            l->specular += t * (s->specular - l->specular);
            l->shininess += t * (s->shininess - l->shininess);
            l->texture += t * (s->texture - l->texture);
            l->eye = material == M_EYE ? 1.0f : 0.0f;
            l->paint = material <= M_LIPS ? 1.0f : 0.0f;
            if (lip_front > -HUGE_VAL &&
                (material == M_CAVITY || material == M_TONGUE || material == M_TEETH)) {
                const float *p = rest + 3 * (size_t)group.vertices[k];
                double depth =
                    (lip_front - (p[0] * (double)r->axis[2][0] + p[1] * (double)r->axis[2][1] +
                                  p[2] * (double)r->axis[2][2])) /
                    r->mm;
                double reach = material == M_CAVITY ? 16.0 : 24.0; /* mm to fall to 1/e */
                l->occlusion = (float)fmax(0.05, exp(-fmax(0.0, depth - 2.0) / reach));
            } else {
                l->occlusion = 1.0f;
            }
        }
    }
    prepare_eyeball(r, rest, "eyeball_l", "eye_centre_l");
    prepare_eyeball(r, rest, "eyeball_r", "eye_centre_r");
}

renderer *renderer_create(const fm_mesh *mesh, int width, int height)
{
    fm_mesh_info info = {.struct_size = sizeof info};
    if (!mesh || width < 1 || height < 1 || width > RENDER_MAX_SIZE || height > RENDER_MAX_SIZE ||
        fm_mesh_get_info(mesh, &info) != FM_OK || info.polygon_count == 0 || info.vertex_count == 0)
        return NULL;
    uint32_t triangles = 0;
    for (uint32_t p = 0; p < info.polygon_count; p++)
        triangles += info.polygon_first[p + 1] - info.polygon_first[p] - 2;
    renderer *r = calloc(1, sizeof *r);
    if (!r)
        return NULL;
    r->mesh = mesh;
    r->vertices = info.vertex_count;
    r->triangles = triangles;
    r->width = width;
    r->height = height;
    r->fov = 20.0 * RENDER_PI / 180.0;
    size_t v = info.vertex_count, samples = (size_t)width * height * SS * SS;
    r->corners = malloc(sizeof *r->corners * 3 * (size_t)triangles);
    r->looks = malloc(sizeof *r->looks * v);
    r->screen = malloc(sizeof *r->screen * 4 * v);
    r->view = malloc(sizeof *r->view * 3 * v);
    r->normal = malloc(sizeof *r->normal * 3 * v);
    r->flip = malloc(triangles);
    r->depth = malloc(sizeof *r->depth * samples);
    r->hit = malloc(sizeof *r->hit * samples);
    r->bary = malloc(sizeof *r->bary * 2 * samples);
    if (!r->corners || !r->looks || !r->screen || !r->view || !r->normal || !r->flip || !r->depth ||
        !r->hit || !r->bary) {
        renderer_destroy(r);
        return NULL;
    }
    /* n-gons as fans around their first corner. */
    uint32_t t = 0;
    for (uint32_t p = 0; p < info.polygon_count; p++) {
        uint32_t first = info.polygon_first[p], n = info.polygon_first[p + 1] - first;
        for (uint32_t k = 1; k + 1 < n; k++, t++) {
            r->corners[3 * (size_t)t + 0] = info.indices[first];
            r->corners[3 * (size_t)t + 1] = info.indices[first + k];
            r->corners[3 * (size_t)t + 2] = info.indices[first + k + 1];
        }
    }
    /* Linear light to sRGB bytes. */
    for (int i = 0; i < GAMMA_LEVELS; i++) {
        double c = (double)i / (GAMMA_LEVELS - 1);
        double s = c <= 0.0031308 ? 12.92 * c : 1.055 * pow(c, 1.0 / 2.4) - 0.055;
        r->gamma[i] = (unsigned char)lround(255.0 * s);
    }
    static const float x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 1};
    if (renderer_set_axes(r, x, y, z) != 0) {
        renderer_destroy(r);
        return NULL;
    }
    return r;
}

void renderer_destroy(renderer *r)
{
    if (!r)
        return;
    free(r->corners);
    free(r->looks);
    free(r->screen);
    free(r->view);
    free(r->normal);
    free(r->flip);
    free(r->depth);
    free(r->hit);
    free(r->bary);
    free(r);
}

int renderer_set_axes(renderer *r, const float left[3], const float up[3], const float forward[3])
{
    if (!r || !left || !up || !forward)
        return -1;
    const float *axes[3] = {left, up, forward};
    for (int k = 0; k < 3; k++) {
        double n = sqrt((double)axes[k][0] * axes[k][0] + (double)axes[k][1] * axes[k][1] +
                        (double)axes[k][2] * axes[k][2]);
        if (!(fabs(n - 1.0) <= 0.01))
            return -1;
    }
    float *rest = malloc(sizeof *rest * 3 * (size_t)r->vertices);
    float *normals = malloc(sizeof *normals * 3 * (size_t)r->vertices);
    if (!rest || !normals || fm_mesh_get_positions(r->mesh, rest, 12) != FM_OK ||
        fm_mesh_compute_normals(r->mesh, NULL, 12, normals, 12) != FM_OK) {
        free(rest);
        free(normals);
        return -1;
    }
    /* The rest pose's box along the axes; its centre back in mesh coordinates. */
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (uint32_t i = 0; i < r->vertices; i++)
        for (int k = 0; k < 3; k++) {
            const float *p = rest + 3 * (size_t)i;
            double t =
                (double)p[0] * axes[k][0] + (double)p[1] * axes[k][1] + (double)p[2] * axes[k][2];
            lo[k] = fmin(lo[k], t);
            hi[k] = fmax(hi[k], t);
        }
    if (!(hi[0] > lo[0]) || !(hi[1] > lo[1])) {
        free(rest);
        free(normals);
        return -1;
    }
    /* Meshes come wound both ways (OBJ files do not say): on the front half of the head, most
     * of the normals point forward when they point out of it. */
    double forwardness = 0.0, middle = 0.5 * (lo[2] + hi[2]);
    for (uint32_t i = 0; i < r->vertices; i++) {
        const float *p = rest + 3 * (size_t)i, *n = normals + 3 * (size_t)i;
        if ((double)p[0] * forward[0] + (double)p[1] * forward[1] + (double)p[2] * forward[2] >
            middle)
            forwardness +=
                (double)n[0] * forward[0] + (double)n[1] * forward[1] + (double)n[2] * forward[2];
    }
    r->outward = forwardness >= 0.0;
    free(normals);
    for (int i = 0; i < 3; i++) {
        r->centre[i] = 0.0f;
        for (int k = 0; k < 3; k++) {
            r->centre[i] += (float)(0.5 * (lo[k] + hi[k]) * axes[k][i]);
            r->axis[k][i] = axes[k][i];
        }
    }
    /* The face's height, with room for an open jaw, in 80% of the frame; its width in 40%. */
    double fit_h = 0.80 * r->height / (hi[1] - lo[1]);
    double fit_w = 0.40 * r->width / (hi[0] - lo[0]);
    r->scale = fit_h < fit_w ? fit_h : fit_w;
    /* Millimetres from the eye centres' distance, else from the box. */
    uint32_t el, er;
    r->mm = (hi[1] - lo[1]) / FACE_HEIGHT_MM;
    if (fm_mesh_find_landmark(r->mesh, "eye_centre_l", &el) == FM_OK &&
        fm_mesh_find_landmark(r->mesh, "eye_centre_r", &er) == FM_OK) {
        double d[3];
        for (int k = 0; k < 3; k++)
            d[k] = (double)rest[3 * (size_t)el + k] - rest[3 * (size_t)er + k];
        if (sqrt(dot3(d, d)) > 0.0)
            r->mm = sqrt(dot3(d, d)) / EYE_DISTANCE_MM;
    }
    prepare_looks(r, rest);
    free(rest);
    return 0;
}

int renderer_set_camera(renderer *r, float field_of_view_degrees)
{
    if (!r || !(field_of_view_degrees >= 0.0f && field_of_view_degrees < 120.0f))
        return -1;
    r->fov = field_of_view_degrees * RENDER_PI / 180.0;
    return 0;
}

/* ---- Projection ---- */

/* The camera of one view: the face turned by yaw about its up axis, seen from distance
 * `distance` (mesh units, perspective) along its forward axis, focal length `focal` in samples;
 * x0 and w the view's columns, in samples. */
typedef struct camera {
    double cos_yaw, sin_yaw, distance, focal, scale, cx, cy;
    int perspective;
} camera;

static camera view_camera(const renderer *r, int view)
{
    camera c;
    int half = r->width / 2;
    double yaw = view == 0 ? 0.0 : THREE_QUARTER_YAW;
    double x0 = view == 0 ? 0 : half, w = view == 0 ? half : r->width - half;
    c.cos_yaw = cos(yaw);
    c.sin_yaw = sin(yaw);
    c.scale = r->scale * SS;
    c.cx = (x0 + 0.5 * w) * SS;
    c.cy = 0.5 * r->height * SS;
    c.perspective = r->fov > 0.0;
    c.focal = c.perspective ? 0.5 * r->height * SS / tan(0.5 * r->fov) : 0.0;
    c.distance = c.perspective ? c.focal / c.scale : 0.0;
    return c;
}

/* A point of the mesh's frame into view space: centred, along the face's axes, turned. */
static void to_view(const renderer *r, const camera *c, const float *p, double out[3])
{
    double d[3] = {(double)p[0] - r->centre[0], (double)p[1] - r->centre[1],
                   (double)p[2] - r->centre[2]};
    double x = dot3f(r->axis[0], d), y = dot3f(r->axis[1], d), z = dot3f(r->axis[2], d);
    out[0] = x * c->cos_yaw + z * c->sin_yaw;
    out[1] = y;
    out[2] = -x * c->sin_yaw + z * c->cos_yaw;
}

/* A direction (no centring) into view space. */
static void direction_to_view(const renderer *r, const camera *c, const float *n, double out[3])
{
    double d[3] = {n[0], n[1], n[2]};
    double x = dot3f(r->axis[0], d), y = dot3f(r->axis[1], d), z = dot3f(r->axis[2], d);
    out[0] = x * c->cos_yaw + z * c->sin_yaw;
    out[1] = y;
    out[2] = -x * c->sin_yaw + z * c->cos_yaw;
}

/* View space to samples: x, y, the depth key (larger is nearer) and 1/w; returns 0 for a point
 * behind (or almost at) the camera. */
static int to_screen(const camera *c, const double v[3], float out[4])
{
    if (!c->perspective) {
        out[0] = (float)(c->cx + c->scale * v[0]);
        out[1] = (float)(c->cy - c->scale * v[1]);
        out[2] = (float)v[2];
        out[3] = 1.0f;
        return 1;
    }
    double dist = c->distance - v[2];
    if (!(dist > 0.05 * c->distance))
        return 0;
    out[0] = (float)(c->cx + c->focal * v[0] / dist);
    out[1] = (float)(c->cy - c->focal * v[1] / dist);
    out[2] = (float)(1.0 / dist);
    out[3] = (float)(1.0 / dist);
    return 1;
}

int renderer_project(const renderer *r, int view, const float point[3], float out_xy[2])
{
    if (!r || (view != 0 && view != 1) || !point || !out_xy)
        return -1;
    camera c = view_camera(r, view);
    double v[3];
    float s[4];
    to_view(r, &c, point, v);
    if (!to_screen(&c, v, s))
        return -1;
    out_xy[0] = s[0] / SS;
    out_xy[1] = s[1] / SS;
    return 0;
}

/* ---- Rasterising: which triangle each sample sees ---- */

static void raster_triangle(renderer *r, uint32_t t, int col0, int col1)
{
    const uint32_t *v = r->corners + 3 * (size_t)t;
    const float *a = r->screen + 4 * (size_t)v[0], *b = r->screen + 4 * (size_t)v[1],
                *c = r->screen + 4 * (size_t)v[2];
    if (a[3] <= 0.0f || b[3] <= 0.0f || c[3] <= 0.0f)
        return;
    double area = (double)(b[0] - a[0]) * (c[1] - a[1]) - (double)(c[0] - a[0]) * (b[1] - a[1]);
    if (!(fabs(area) > 1e-12))
        return;
    int sw = r->width * SS, sh = r->height * SS;
    double xmin = fmin(a[0], fmin(b[0], c[0])), xmax = fmax(a[0], fmax(b[0], c[0]));
    double ymin = fmin(a[1], fmin(b[1], c[1])), ymax = fmax(a[1], fmax(b[1], c[1]));
    if (xmax < col0 || xmin > col1 || ymax < 0 || ymin > sh)
        return;
    int x0 = (int)fmax(floor(xmin), col0), x1 = (int)fmin(ceil(xmax), col1 - 1);
    int y0 = (int)fmax(floor(ymin), 0), y1 = (int)fmin(ceil(ymax), sh - 1);
    double inv = 1.0 / area;
    /* The barycentrics are affine in the sample position: step them along each row. */
    double du = (c[1] - a[1]) * inv, dw = -(b[1] - a[1]) * inv;
    float dz = (float)(du * (b[2] - a[2]) + dw * (c[2] - a[2]));
    for (int y = y0; y <= y1; y++) {
        double px = x0 + 0.5, py = y + 0.5;
        double u = ((px - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (py - a[1])) * inv;
        double w = ((b[0] - a[0]) * (py - a[1]) - (px - a[0]) * (b[1] - a[1])) * inv;
        float z = (float)(a[2] + u * (b[2] - a[2]) + w * (c[2] - a[2]));
        size_t i = (size_t)y * sw + x0;
        for (int x = x0; x <= x1; x++, i++, u += du, w += dw, z += dz) {
            if (u < 0.0 || w < 0.0 || u + w > 1.0 || z <= r->depth[i])
                continue;
            r->depth[i] = z;
            r->hit[i] = t;
            r->bary[2 * i] = (float)u;
            r->bary[2 * i + 1] = (float)w;
        }
    }
}

/* ---- Shading ---- */

/* Lights in view space, toward the light: a key from the upper left front, a fill from the
 * right, and ambient that is a little brighter from above. */
static const double KEY[3] = {-0.4776, 0.5174, 0.7100}, FILL[3] = {0.7014, 0.0501, 0.7111};
#define KEY_POWER 0.95
#define FILL_POWER 0.28
#define AMBIENT 0.16
#define SKY 0.06

/* The colour of the eyeball at the interpolated rest direction e (its front along +z). */
static void eye_colour(const look *l, const double e[3], double albedo[3])
{
    double lateral = sqrt(e[0] * e[0] + e[1] * e[1]);
    double angle = atan2(lateral, e[2]);
    double around = atan2(e[1], e[0]);
    static const double iris_a[3] = {0.07, 0.13, 0.17}, iris_b[3] = {0.16, 0.19, 0.14};
    static const double pupil[3] = {0.008, 0.008, 0.010};
    double radial = angle / (l->iris > 0.0f ? l->iris : 1.0);
    /* Streaks round the iris, lighter near the pupil, a darker ring at the edge. */
    double streak = 0.5 + 0.5 * sin(around * 29.0 + 3.0 * sin(around * 7.0));
    double iris[3];
    for (int k = 0; k < 3; k++) {
        iris[k] = iris_a[k] + (iris_b[k] - iris_a[k]) * (1.0 - radial) * 0.8 + 0.03 * streak;
        iris[k] *= 1.0 - 0.55 * smoothstep(0.75, 1.0, radial);
    }
    double edge = 0.02; /* radians of blend at each boundary */
    double in_iris = 1.0 - smoothstep(l->iris - edge, l->iris + edge, angle);
    double in_pupil = 1.0 - smoothstep(l->pupil - edge, l->pupil + edge, angle);
    for (int k = 0; k < 3; k++) {
        double c = albedo[k] + in_iris * (iris[k] - albedo[k]);
        albedo[k] = c + in_pupil * (pupil[k] - c);
    }
}

/* How much of the lips' colour the skin at rest point p (along the axes, mm) takes: the upper
 * lip rises from the mouth line (the corners and the lip mids) to a bow, the lower one falls
 * below it, both narrowing to the corners. */
static double lip_paint(const renderer *r, const double p[3])
{
    const double *cl = r->lip_corner[0], *cr = r->lip_corner[1];
    double cx = 0.5 * (cl[0] + cr[0]), w = 0.5 * fabs(cl[0] - cr[0]) + 1.0;
    double front = fmax(r->lip_mid[0][2], r->lip_mid[1][2]);
    double s = (p[0] - cx) / w;
    if (!(w > 1.5) || fabs(s) >= 1.0 || p[2] < front - 14.0)
        return 0.0;
    double s2 = s * s, corner_y = 0.5 * (cl[1] + cr[1]);
    double line_u = r->lip_mid[0][1] + (corner_y - r->lip_mid[0][1]) * s2;
    double line_l = r->lip_mid[1][1] + (corner_y - r->lip_mid[1][1]) * s2;
    double taper = pow(1.0 - s2, 0.55);
    double top = line_u + 7.0 * taper * (1.0 - 0.16 * exp(-s2 / 0.012)); /* the bow's dip */
    double bottom = line_l - 8.5 * taper;
    double inside = fmin(top - p[1], p[1] - bottom); /* mm inside the outline, vertically */
    return smoothstep(-0.5, 0.9, inside) * (1.0 - smoothstep(0.88, 1.0, fabs(s)));
}

/* How much of the brows' colour the skin at p takes: a band along each brow from its inner
 * landmark to its outer one, arched, thinning outward, with a streaked edge like hair. */
static double brow_paint(const renderer *r, const double p[3])
{
    double best = 0.0;
    for (int side = 0; side < 2; side++) {
        const double *a = r->brow[side][0], *b = r->brow[side][1];
        double d[2] = {b[0] - a[0], b[1] - a[1]}, len2 = d[0] * d[0] + d[1] * d[1];
        if (!(len2 > 1.0) || p[2] < fmin(a[2], b[2]) - 15.0)
            continue;
        double len = sqrt(len2), q[2] = {p[0] - a[0], p[1] - a[1]};
        double s = (q[0] * d[0] + q[1] * d[1]) / len2;
        double n[2] = {-d[1] / len, d[0] / len};
        if (n[1] < 0.0) {
            n[0] = -n[0];
            n[1] = -n[1];
        }
        double arch = 2.5 * sin(RENDER_PI * clamp01(s));
        double h = q[0] * n[0] + q[1] * n[1] - arch;
        double half = 4.8 - 3.2 * clamp01(s);
        double t = (1.0 - smoothstep(half - 1.2, half + 0.5, fabs(h))) *
                   smoothstep(-0.10, 0.04, s) * (1.0 - smoothstep(0.94, 1.08, s));
        if (t <= best)
            continue;
        double along[3] = {(q[0] * d[0] + q[1] * d[1]) / len / 0.9, h / 0.35, p[2]};
        best = fmax(best, t * (0.7 + 0.3 * value_noise(along)));
    }
    return best;
}

/* The linear colour a sample sees: triangle t at screen barycentrics (u, w). */
static void shade(const renderer *r, const camera *cam, uint32_t t, double u, double w,
                  double out[3])
{
    const uint32_t *v = r->corners + 3 * (size_t)t;
    double b[3] = {1.0 - u - w, u, w};
    /* Perspective-correct weights: screen barycentrics over w, normalised. */
    double sum = 0.0;
    for (int k = 0; k < 3; k++) {
        b[k] *= r->screen[4 * (size_t)v[k] + 3];
        sum += b[k];
    }
    for (int k = 0; k < 3; k++)
        b[k] /= sum;
    double pos[3] = {0, 0, 0}, n[3] = {0, 0, 0}, albedo[3] = {0, 0, 0}, e[3] = {0, 0, 0};
    double rest[3] = {0, 0, 0}, spec = 0, shininess = 0, texture = 0, occlusion = 0, eye = 0;
    double iris = 0, pupil = 0, paint = 0;
    for (int k = 0; k < 3; k++) {
        const look *l = &r->looks[v[k]];
        for (int c = 0; c < 3; c++) {
            pos[c] += b[k] * r->view[3 * (size_t)v[k] + c];
            n[c] += b[k] * r->normal[3 * (size_t)v[k] + c];
            albedo[c] += b[k] * l->albedo[c];
            e[c] += b[k] * l->eye_dir[c];
            rest[c] += b[k] * l->rest_mm[c];
        }
        spec += b[k] * l->specular;
        shininess += b[k] * l->shininess;
        texture += b[k] * l->texture;
        occlusion += b[k] * l->occlusion;
        eye += b[k] * l->eye;
        iris += b[k] * l->iris;
        pupil += b[k] * l->pupil;
        paint += b[k] * l->paint;
    }
    if (r->flip[t] & SEEN_BACK)
        for (int c = 0; c < 3; c++)
            n[c] = -n[c];
    if ((r->flip[t] & SEEN_INSIDE) && paint > 0.5) {
        /* The skin's inside, seen through the mouth (or past a mask's edge): the mouth's own
         * dark red, not skin. */
        for (int c = 0; c < 3; c++)
            albedo[c] = 0.6 * SURFACES[M_CAVITY].albedo[c];
        spec = 0.02;
        texture = 0.0;
        paint = 0.0;
    }
    normalise(n);
    double to_eye[3] = {0, 0, 1};
    if (cam->perspective) {
        to_eye[0] = -pos[0];
        to_eye[1] = -pos[1];
        to_eye[2] = cam->distance - pos[2];
        normalise(to_eye);
    }
    if (eye > 0.5) {
        look l = {.iris = (float)iris, .pupil = (float)pupil};
        eye_colour(&l, e, albedo);
    }
    if (paint > 0.5 && (r->lips || r->brows)) {
        double lips = r->lips ? lip_paint(r, rest) : 0.0;
        double brow = r->brows ? 0.9 * brow_paint(r, rest) : 0.0;
        const surface *ls = &SURFACES[M_LIPS], *bs = &SURFACES[M_BROW];
        for (int c = 0; c < 3; c++) {
            albedo[c] += lips * (ls->albedo[c] - albedo[c]);
            albedo[c] += brow * (bs->albedo[c] - albedo[c]);
        }
        spec += lips * (ls->specular - spec) + brow * (bs->specular - spec);
        shininess += lips * (ls->shininess - shininess);
    }
    if (texture > 0.0) {
        /* Fine pores and larger blotches, the blotches reddening a little. */
        double p1[3] = {rest[0] / 1.4, rest[1] / 1.4, rest[2] / 1.4};
        double fine = texture * 0.6 * (value_noise(p1) - 0.5);
        for (int c = 0; c < 3; c++)
            albedo[c] *= 1.0 + fine;
    }
    double light = AMBIENT + SKY * n[1], highlight = 0.0;
    const double *dirs[2] = {KEY, FILL};
    const double power[2] = {KEY_POWER, FILL_POWER};
    for (int i = 0; i < 2; i++) {
        const double *l = dirs[i];
        double lambert = dot3(n, l);
        if (lambert <= 0.0)
            continue;
        light += power[i] * lambert;
        double h[3] = {l[0] + to_eye[0], l[1] + to_eye[1], l[2] + to_eye[2]};
        normalise(h);
        double nh = dot3(n, h);
        if (nh > 0.0)
            highlight += power[i] * spec * pow(nh, shininess) * fmin(1.0, 4.0 * lambert);
    }
    for (int c = 0; c < 3; c++)
        out[c] = occlusion * (albedo[c] * light + highlight);
}

/* The background's linear grey at sample row y of h: lighter at the top. */
static double background(int y, int h)
{
    double t = (y + 0.5) / h;
    return 0.16 - 0.11 * t;
}

static unsigned char encode(const renderer *r, double linear)
{
    double c = clamp01(linear);
    return r->gamma[(int)lround(c * (GAMMA_LEVELS - 1))];
}

/* The distance from the camera (mesh units, up to a constant for orthographic views) that a
 * sample's depth key stands for. */
static double sample_distance(const camera *c, float key)
{
    return c->perspective ? 1.0 / key : -key;
}

/* Screen barycentrics of corners 1 and 2 of triangle t at sample position (x, y). */
static void barycentrics(const renderer *r, uint32_t t, double x, double y, double *u, double *w)
{
    const uint32_t *v = r->corners + 3 * (size_t)t;
    const float *a = r->screen + 4 * (size_t)v[0], *b = r->screen + 4 * (size_t)v[1],
                *c = r->screen + 4 * (size_t)v[2];
    double area = (double)(b[0] - a[0]) * (c[1] - a[1]) - (double)(c[0] - a[0]) * (b[1] - a[1]);
    *u = ((x - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (y - a[1])) / area;
    *w = ((b[0] - a[0]) * (y - a[1]) - (x - a[0]) * (b[1] - a[1])) / area;
}

/* Draws one view into the image's columns [x0, x1): project, rasterise, shade. */
static void draw_view(renderer *r, render_image *image, const float *positions,
                      const float *normals, int view, int x0, int x1)
{
    camera cam = view_camera(r, view);
    for (uint32_t i = 0; i < r->vertices; i++) {
        double p[3], n[3];
        to_view(r, &cam, positions + 3 * (size_t)i, p);
        direction_to_view(r, &cam, normals + 3 * (size_t)i, n);
        float *s = r->screen + 4 * (size_t)i;
        int finite = isfinite(p[0]) && isfinite(p[1]) && isfinite(p[2]);
        if (!finite || !to_screen(&cam, p, s))
            s[3] = 0.0f;
        for (int k = 0; k < 3; k++) {
            r->view[3 * (size_t)i + k] = (float)p[k];
            r->normal[3 * (size_t)i + k] = isfinite(n[k]) ? (float)n[k] : 0.0f;
        }
    }
    /* A triangle seen from its back side (its winding turns the other way on screen than its
     * normal says) gets its normals turned toward the viewer. */
    for (uint32_t t = 0; t < r->triangles; t++) {
        const uint32_t *v = r->corners + 3 * (size_t)t;
        const float *a = r->view + 3 * (size_t)v[0], *b = r->view + 3 * (size_t)v[1],
                    *c = r->view + 3 * (size_t)v[2];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double g[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                       e1[0] * e2[1] - e1[1] * e2[0]};
        double to_eye[3] = {0, 0, 1};
        if (cam.perspective) {
            to_eye[0] = -a[0];
            to_eye[1] = -a[1];
            to_eye[2] = cam.distance - a[2];
        }
        int back = dot3(g, to_eye) < 0.0;
        r->flip[t] = (unsigned char)(back ? SEEN_BACK : 0);
        if (back == r->outward)
            r->flip[t] |= SEEN_INSIDE;
    }
    int sw = r->width * SS, sh = r->height * SS;
    int col0 = x0 * SS, col1 = x1 * SS;
    for (int y = 0; y < sh; y++)
        for (int x = col0; x < col1; x++) {
            size_t i = (size_t)y * sw + x;
            r->depth[i] = -HUGE_VALF;
            r->hit[i] = NO_TRIANGLE;
        }
    for (uint32_t t = 0; t < r->triangles; t++)
        raster_triangle(r, t, col0, col1);
    /* Each pixel: one shading at its centre when its samples see one smooth stretch of surface
     * (all of them hit, at about the same depth, on triangles of the same kind), extrapolating
     * the first sample's triangle by under a pixel, else each sample's, averaged in linear
     * light: the edges, where it matters, get the 2 x 2 samples. */
    double step = 0.3 * r->mm; /* mesh units of depth that count as one stretch */
    for (int py = 0; py < r->height; py++)
        for (int px = x0; px < x1; px++) {
            double sum[3] = {0, 0, 0};
            size_t s0 = (size_t)(py * SS) * sw + (size_t)(px * SS);
            uint32_t first = r->hit[s0];
            int smooth = first != NO_TRIANGLE;
            double d0 = smooth ? sample_distance(&cam, r->depth[s0]) : 0.0;
            const look *l0 = smooth ? &r->looks[r->corners[3 * (size_t)first]] : NULL;
            for (int j = 0; j < SS && smooth; j++)
                for (int k = 0; k < SS; k++) {
                    size_t i = s0 + (size_t)j * sw + k;
                    uint32_t t = r->hit[i];
                    if (t == first)
                        continue;
                    const look *l = t == NO_TRIANGLE ? NULL : &r->looks[r->corners[3 * (size_t)t]];
                    if (!l || l->eye != l0->eye || l->paint != l0->paint ||
                        fabs(sample_distance(&cam, r->depth[i]) - d0) > step) {
                        smooth = 0;
                        break;
                    }
                }
            if (smooth) {
                double u, w;
                barycentrics(r, first, (px + 0.5) * SS, (py + 0.5) * SS, &u, &w);
                shade(r, &cam, first, u, w, sum);
            } else {
                for (int j = 0; j < SS; j++)
                    for (int k = 0; k < SS; k++) {
                        size_t i = s0 + (size_t)j * sw + k;
                        double c[3];
                        if (r->hit[i] == NO_TRIANGLE) {
                            c[0] = c[1] = c[2] = background(py * SS + j, sh);
                        } else {
                            shade(r, &cam, r->hit[i], r->bary[2 * i], r->bary[2 * i + 1], c);
                        }
                        for (int m = 0; m < 3; m++)
                            sum[m] += c[m] / (SS * SS);
                    }
            }
            unsigned char *out = image->rgb + 3 * ((size_t)py * r->width + px);
            for (int m = 0; m < 3; m++)
                out[m] = encode(r, sum[m]);
        }
}

int renderer_draw(renderer *r, render_image *image, const float *positions, const float *normals)
{
    if (!r || !image || !image->rgb || !positions || !normals || image->width != r->width ||
        image->height != r->height)
        return -1;
    int half = r->width / 2;
    draw_view(r, image, positions, normals, 0, 0, half);
    draw_view(r, image, positions, normals, 1, half, r->width);
    return 0;
}
