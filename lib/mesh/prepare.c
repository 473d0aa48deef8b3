/* Mesh preparation: a copy of a mesh without the polygons that close its mouth and eyes.
 *
 * Scans and the MediaPipe mesh close each slit (mouth, lid gap) with a strip of polygons that
 * join the upper contour to the lower one. The strip is found by walking it rather than by
 * testing every polygon against a line, because near the slit's ends the lips or lids meet at
 * an angle to any straight line, and a line test takes the skin around the corners for strip:
 *  - the walk starts at the two mid landmarks (upper, lower), which sit on opposite sides of
 *    the gap, with the polygons at either mid that reach across the gap;
 *  - it steps from polygon to polygon across "rungs", edges joining an upper vertex to a lower
 *    one; each new corner is upper or lower by where it lies across the slit relative to the
 *    rung it was reached from, or the slit's end when it lies half way (the margins meet
 *    there) or is a corner landmark; ends stop the walk;
 *  - a polygon joins the strip only if all its corners lie between the corner landmarks, near
 *    the slit's line, not far behind the rung (an eyeball or a mouth bag lies behind the
 *    opening along the face's forward axis) and keep one side each.
 * A mesh whose slits are open has no polygon joining the two mids' sides, and one whose mids
 * coincide has no gap: nothing is removed from either. All lengths are in units of the face
 * (eye distance) in a frame built from the landmarks, so the result does not depend on the
 * mesh's position, orientation or scale. */
#include <math.h>
#include <string.h>

#include "error.h"
#include "landmark_file.h"
#include "mesh.h"

#define FN "fm_mesh_prepare"

/* Where a new corner may lie across the slit, in units of the rung it is reached from (the
 * rung's ends are at +-0.5): within END_BAND of its middle it is the slit's end; past
 * REACH_MAX it is not part of a strip across this rung. */
#define END_BAND 0.1
#define REACH_MAX 1.5
/* Tolerances in units of the slit's width (corner to corner). */
#define ALONG_SLACK 0.02 /* how far past a corner landmark a strip corner may lie */
#define ACROSS_BAND 0.25 /* how far from the corners' line a strip corner may lie */
#define DEPTH_SLACK 0.02 /* plus a quarter of the rung, how far behind the rung a corner may be */
#define GAP_MIN 0.01     /* mids closer than this across the slit: no gap to open */

void fm_mesh_prepare_desc_default(fm_mesh_prepare_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
    desc->flags = FM_PREPARE_MOUTH | FM_PREPARE_EYES;
}

/* The face's frame: origin, unit axes left, up, forward and the unit of length. */
typedef struct frame {
    double origin[3], axis[3][3], scale;
} frame;

static void position(const fm_mesh *m, uint32_t v, double p[3])
{
    p[0] = m->x[v];
    p[1] = m->y[v];
    p[2] = m->z[v];
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static double normalise(double a[3])
{
    double n = sqrt(dot3(a, a));
    if (n > 0.0 && isfinite(n))
        for (int k = 0; k < 3; k++)
            a[k] /= n;
    return n;
}

/* Frame coordinates (left, up, forward) of vertex v. */
static void frame_coords(const fm_mesh *m, const frame *f, uint32_t v, double q[3])
{
    double p[3];
    position(m, v, p);
    for (int k = 0; k < 3; k++)
        p[k] -= f->origin[k];
    for (int k = 0; k < 3; k++)
        q[k] = dot3(f->axis[k], p) / f->scale;
}

/* The landmarks the preparation reads. */
enum {
    MOUTH_L,
    MOUTH_R,
    LIP_UPPER,
    LIP_LOWER,
    INNER_L,
    INNER_R,
    OUTER_L,
    OUTER_R,
    LID_UPPER_L,
    LID_UPPER_R,
    LID_LOWER_L,
    LID_LOWER_R,
    LANDMARK_COUNT
};

static const char *const LANDMARK_NAMES[LANDMARK_COUNT] = {
    "mouth_corner_l",     "mouth_corner_r",     "lip_upper_mid",      "lip_lower_mid",
    "eye_inner_l",        "eye_inner_r",        "eye_outer_l",        "eye_outer_r",
    "eyelid_upper_mid_l", "eyelid_upper_mid_r", "eyelid_lower_mid_l", "eyelid_lower_mid_r"};

/* Looks up the landmarks; those in `needed` (bits of the enum) must be there. */
static fm_result find_landmarks(const fm__landmark_list *list, unsigned needed, uint32_t *v,
                                fm_error *err)
{
    for (int k = 0; k < LANDMARK_COUNT; k++) {
        v[k] = UINT32_MAX;
        if (!fm__landmark_list_find(list, LANDMARK_NAMES[k], &v[k]) && (needed >> k & 1u))
            return fm__fail(
                err, FM_ERR_NOT_FOUND, FN ": the mesh has no landmark '%s' (%s)", LANDMARK_NAMES[k],
                k <= LIP_LOWER
                    ? "needed to find the mouth"
                    : (k <= OUTER_R ? "needed for the face's axes" : "needed to find the eyes"));
    }
    return FM_OK;
}

/* Left from the sided pairs (names give the sides), up from the mouth to the eyes, forward
 * = left x up; origin the mouth centre; unit the distance between the eyes' corner midpoints. */
static fm_result build_frame(const fm_mesh *m, const uint32_t *v, frame *f, fm_error *err)
{
    static const int pairs[3][2] = {{INNER_L, INNER_R}, {OUTER_L, OUTER_R}, {MOUTH_L, MOUTH_R}};
    double left[3] = {0, 0, 0}, eyes[3] = {0, 0, 0}, mouth[3], el[3], er[3], p[3], q[3];
    for (int k = 0; k < 3; k++) {
        position(m, v[pairs[k][0]], p);
        position(m, v[pairs[k][1]], q);
        for (int i = 0; i < 3; i++)
            left[i] += p[i] - q[i];
    }
    position(m, v[INNER_L], p);
    position(m, v[OUTER_L], q);
    for (int i = 0; i < 3; i++)
        el[i] = 0.5 * (p[i] + q[i]);
    position(m, v[INNER_R], p);
    position(m, v[OUTER_R], q);
    for (int i = 0; i < 3; i++)
        er[i] = 0.5 * (p[i] + q[i]);
    position(m, v[MOUTH_L], p);
    position(m, v[MOUTH_R], q);
    for (int i = 0; i < 3; i++) {
        mouth[i] = 0.5 * (p[i] + q[i]);
        eyes[i] = 0.5 * (el[i] + er[i]) - mouth[i];
    }
    double diff[3] = {el[0] - er[0], el[1] - er[1], el[2] - er[2]};
    double scale = sqrt(dot3(diff, diff));
    double left_n = normalise(left);
    double along = dot3(eyes, left);
    for (int i = 0; i < 3; i++)
        eyes[i] -= along * left[i];
    double up_n = normalise(eyes);
    if (!(scale > 0.0) || !isfinite(scale) || !(left_n > 1e-6 * scale) || !(up_n > 1e-3 * scale))
        return fm__fail(err, FM_ERR_DEGENERATE,
                        FN ": the eye and mouth corner landmarks do not span a face (the eyes "
                           "coincide, or the mouth lies on the line through them)");
    memcpy(f->origin, mouth, sizeof mouth);
    memcpy(f->axis[0], left, sizeof left);
    memcpy(f->axis[1], eyes, sizeof eyes);
    f->axis[2][0] = left[1] * eyes[2] - left[2] * eyes[1];
    f->axis[2][1] = left[2] * eyes[0] - left[0] * eyes[2];
    f->axis[2][2] = left[0] * eyes[1] - left[1] * eyes[0];
    f->scale = scale;
    return FM_OK;
}

/* A slit between two corner landmarks, with its two mids, in the frame's (left, up) plane. */
typedef struct slit {
    uint32_t upper, lower; /* the mid landmarks */
    uint32_t corner[2];    /* the ends: always the slit's end when reached */
    double along[2];       /* unit direction corner[0] -> corner[1] */
    double across[2];      /* perpendicular to it */
    double along_min, along_max, across_line, width;
} slit;

enum { SIDE_NONE = 0, SIDE_UPPER, SIDE_LOWER, SIDE_END };

/* The walk's state, shared by the slits (side is cleared for each). */
typedef struct walk {
    const fm_mesh *mesh;
    const frame *frame;
    unsigned char *side;    /* per vertex */
    unsigned char *removed; /* per polygon: 1 once it joined a strip */
    uint32_t *queue;        /* polygons of the current strip, in walk order */
    uint32_t queued;
} walk;

static double along_of(const slit *s, const double q[3])
{
    return s->along[0] * q[0] + s->along[1] * q[1];
}

static double across_of(const slit *s, const double q[3])
{
    return s->across[0] * q[0] + s->across[1] * q[1];
}

static fm_result slit_init(const walk *w, slit *s, uint32_t corner0, uint32_t corner1,
                           uint32_t upper, uint32_t lower)
{
    double a[3], b[3];
    frame_coords(w->mesh, w->frame, corner0, a);
    frame_coords(w->mesh, w->frame, corner1, b);
    double d[2] = {b[0] - a[0], b[1] - a[1]};
    s->width = sqrt(d[0] * d[0] + d[1] * d[1]);
    if (!(s->width > 1e-6))
        return FM_ERR_DEGENERATE;
    s->along[0] = d[0] / s->width;
    s->along[1] = d[1] / s->width;
    s->across[0] = -s->along[1];
    s->across[1] = s->along[0];
    s->along_min = along_of(s, a);
    s->along_max = along_of(s, b);
    s->across_line = across_of(s, a);
    s->corner[0] = corner0;
    s->corner[1] = corner1;
    s->upper = upper;
    s->lower = lower;
    return FM_OK;
}

static int has_corner(const fm_mesh *m, uint32_t p, uint32_t v)
{
    for (uint32_t c = m->polygon_first[p]; c < m->polygon_first[p + 1]; c++)
        if (m->indices[c] == v)
            return 1;
    return 0;
}

/* Tries to add polygon p to the strip, reached across (a, b), a on the upper side and b on
 * the lower. A seed (a polygon at a mid that need not hold the other mid) must reach the
 * other side itself. On success the corners' sides are recorded and p is queued. */
static void try_add(walk *w, const slit *s, uint32_t p, uint32_t a, uint32_t b, int seed)
{
    const fm_mesh *m = w->mesh;
    if (w->removed[p])
        return;
    double qa[3], qb[3];
    frame_coords(m, w->frame, a, qa);
    frame_coords(m, w->frame, b, qb);
    double ca = across_of(s, qa), cb = across_of(s, qb), gap = ca - cb;
    if (!(gap > 1e-9))
        return;
    double rung[3] = {qa[0] - qb[0], qa[1] - qb[1], qa[2] - qb[2]};
    /* How far behind the rung a corner may lie: the skin may curve back along the slit, as
     * steeply as 45 degrees; anything further back is behind the opening. */
    double floor_f =
        (qa[2] < qb[2] ? qa[2] : qb[2]) - (0.25 * sqrt(dot3(rung, rung)) + DEPTH_SLACK * s->width);
    double mid_along = 0.5 * (along_of(s, qa) + along_of(s, qb));
    unsigned char sides[64];
    uint32_t first = m->polygon_first[p], n = m->polygon_first[p + 1] - first;
    if (n > sizeof sides)
        return; /* no strip polygon has that many corners */
    int reaches_upper = 0, reaches_lower = 0;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t c = m->indices[first + k];
        if (c == a || c == b) {
            sides[k] = c == a ? SIDE_UPPER : SIDE_LOWER;
            reaches_upper |= c == a;
            reaches_lower |= c == b;
            continue;
        }
        double q[3];
        frame_coords(m, w->frame, c, q);
        double t = along_of(s, q), slack = ALONG_SLACK * s->width;
        if (t < s->along_min - slack || t > s->along_max + slack)
            return;
        if (fabs(across_of(s, q) - s->across_line) > ACROSS_BAND * s->width)
            return;
        if (q[2] < floor_f - fabs(t - mid_along))
            return;
        double o = (across_of(s, q) - 0.5 * (ca + cb)) / gap;
        if (fabs(o) > REACH_MAX)
            return;
        unsigned char side = c == s->corner[0] || c == s->corner[1] ? SIDE_END
                             : fabs(o) < END_BAND                   ? SIDE_END
                             : o > 0.0                              ? SIDE_UPPER
                                                                    : SIDE_LOWER;
        if (w->side[c] != SIDE_NONE && w->side[c] != side)
            return; /* a vertex keeps one side */
        sides[k] = side;
        reaches_upper |= side == SIDE_UPPER;
        reaches_lower |= side == SIDE_LOWER;
    }
    if (seed && !(reaches_upper && reaches_lower))
        return;
    for (uint32_t k = 0; k < n; k++)
        w->side[m->indices[first + k]] = sides[k];
    w->removed[p] = 1;
    w->queue[w->queued++] = p;
}

/* Removes the strip closing the slit; returns how many polygons it had. */
static uint32_t open_slit(walk *w, const slit *s)
{
    const fm_mesh *m = w->mesh;
    memset(w->side, SIDE_NONE, m->vertex_count);
    w->queued = 0;
    double qu[3], ql[3];
    frame_coords(m, w->frame, s->upper, qu);
    frame_coords(m, w->frame, s->lower, ql);
    if (s->upper == s->lower || !(across_of(s, qu) - across_of(s, ql) > GAP_MIN * s->width))
        return 0; /* the mids touch (or lie the wrong way round): no gap to open */
    w->side[s->upper] = SIDE_UPPER;
    w->side[s->lower] = SIDE_LOWER;
    for (int end = 0; end < 2; end++) {
        uint32_t mid = end == 0 ? s->upper : s->lower;
        for (uint32_t k = m->vertex_polygon_first[mid]; k < m->vertex_polygon_first[mid + 1]; k++)
            try_add(w, s, m->vertex_polygons[k], s->upper, s->lower, 1);
    }
    for (uint32_t next = 0; next < w->queued; next++) {
        uint32_t p = w->queue[next], first = m->polygon_first[p];
        uint32_t n = m->polygon_first[p + 1] - first;
        for (uint32_t k = 0; k < n; k++) {
            uint32_t x = m->indices[first + k], y = m->indices[first + (k + 1) % n];
            if (!((w->side[x] == SIDE_UPPER && w->side[y] == SIDE_LOWER) ||
                  (w->side[x] == SIDE_LOWER && w->side[y] == SIDE_UPPER)))
                continue;
            uint32_t up = w->side[x] == SIDE_UPPER ? x : y, low = up == x ? y : x;
            for (uint32_t j = m->vertex_polygon_first[x]; j < m->vertex_polygon_first[x + 1]; j++) {
                uint32_t q = m->vertex_polygons[j];
                if (q != p && has_corner(m, q, y))
                    try_add(w, s, q, up, low, 0);
            }
        }
    }
    return w->queued;
}

/* The new mesh: the kept polygons with their UVs, every vertex, group and merged landmark. */
static fm_result build_copy(const fm_mesh *m, const unsigned char *removed,
                            const fm__landmark_list *list, const fm_allocator *given,
                            const fm_allocator *a, fm_mesh **out, fm_error *err)
{
    size_t positions_size = (size_t)m->vertex_count * 3 * sizeof(float);
    size_t sizes_size = (size_t)(m->polygon_count ? m->polygon_count : 1) * sizeof(uint32_t);
    size_t indices_size = (size_t)(m->index_count ? m->index_count : 1) * sizeof(uint32_t);
    size_t uvs_size = m->corner_uvs ? (size_t)m->index_count * 2 * sizeof(float) : 0;
    size_t groups_size =
        (size_t)(m->group_count ? m->group_count : 1) * sizeof(fm_vertex_group_desc);
    float *positions = fm__alloc(a, positions_size);
    uint32_t *sizes = fm__alloc(a, sizes_size);
    uint32_t *indices = fm__alloc(a, indices_size);
    float *uvs = uvs_size ? fm__alloc(a, uvs_size) : NULL;
    fm_vertex_group_desc *groups = fm__alloc(a, groups_size);
    fm_result r = FM_OK;
    if (!positions || !sizes || !indices || (uvs_size && !uvs) || !groups)
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    if (r == FM_OK) {
        for (uint32_t v = 0; v < m->vertex_count; v++) {
            positions[3 * v] = m->x[v];
            positions[3 * v + 1] = m->y[v];
            positions[3 * v + 2] = m->z[v];
        }
        uint32_t polygons = 0, corners = 0;
        for (uint32_t p = 0; p < m->polygon_count; p++) {
            if (removed[p])
                continue;
            for (uint32_t c = m->polygon_first[p]; c < m->polygon_first[p + 1]; c++) {
                indices[corners] = m->indices[c];
                if (uvs) {
                    uvs[2 * corners] = m->corner_uvs[2 * c];
                    uvs[2 * corners + 1] = m->corner_uvs[2 * c + 1];
                }
                corners++;
            }
            sizes[polygons++] = m->polygon_first[p + 1] - m->polygon_first[p];
        }
        for (uint32_t g = 0; g < m->group_count; g++) {
            groups[g].name = m->groups[g].name;
            groups[g].vertices = m->groups[g].vertices;
            groups[g].weights = m->groups[g].weights;
            groups[g].count = m->groups[g].count;
        }
        fm_mesh_desc d;
        fm_mesh_desc_default(&d);
        d.vertex_count = m->vertex_count;
        d.positions = positions;
        d.polygon_count = polygons;
        d.polygon_sizes = sizes;
        d.indices = indices;
        d.index_count = corners;
        d.corner_uvs = uvs;
        d.groups = groups;
        d.group_count = m->group_count;
        d.landmarks = list->items;
        d.landmark_count = list->count;
        d.allocator = given;
        fm_error inner;
        r = fm_mesh_create(&d, out, &inner);
        if (r != FM_OK)
            fm__fail_from(err, r, FN, &inner);
    }
    fm__free(a, positions, positions_size);
    fm__free(a, sizes, sizes_size);
    fm__free(a, indices, indices_size);
    fm__free(a, uvs, uvs_size);
    fm__free(a, groups, groups_size);
    return r;
}

fm_result fm_mesh_prepare(const fm_mesh *mesh, const fm_mesh_prepare_desc *desc, fm_mesh **out,
                          fm_mesh_prepare_info *info, fm_error *err)
{
    if (out)
        *out = NULL;
    if (!mesh || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": mesh and out must not be NULL");
    if (info && info->struct_size < sizeof(uint32_t))
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        FN ": info->struct_size is %u (set it to sizeof(fm_mesh_prepare_info))",
                        (unsigned)info->struct_size);
    fm_mesh_prepare_desc d;
    fm_mesh_prepare_desc_default(&d);
    fm_result r = fm__desc_read(err, FN, "desc", &d, sizeof d, desc);
    if (r != FM_OK)
        return r;
    const uint32_t known = FM_PREPARE_MOUTH | FM_PREPARE_EYES;
    if (d.flags & ~known)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        FN ": flags 0x%x has bits that are no FM_PREPARE_* flag (0x%x)",
                        (unsigned)d.flags, (unsigned)(d.flags & ~known));
    if (d.reserved != 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": reserved must be 0 (got %u)",
                        (unsigned)d.reserved);
    uint32_t flags = d.flags ? d.flags : known;
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);

    fm__landmark_list list;
    r = fm__landmarks_merge(mesh, d.landmarks_path, d.landmarks, d.landmark_count, &a, &list, err,
                            FN);
    if (r != FM_OK)
        return r;
    unsigned needed = 1u << MOUTH_L | 1u << MOUTH_R | 1u << INNER_L | 1u << INNER_R |
                      1u << OUTER_L | 1u << OUTER_R;
    if (flags & FM_PREPARE_MOUTH)
        needed |= 1u << LIP_UPPER;
    if (flags & FM_PREPARE_EYES)
        needed |= 1u << LID_UPPER_L | 1u << LID_UPPER_R | 1u << LID_LOWER_L | 1u << LID_LOWER_R;
    uint32_t v[LANDMARK_COUNT];
    frame f;
    walk w;
    memset(&w, 0, sizeof w);
    size_t side_size = mesh->vertex_count ? mesh->vertex_count : 1;
    size_t poly_size = mesh->polygon_count ? mesh->polygon_count : 1;
    fm_mesh_prepare_info result;
    memset(&result, 0, sizeof result);
    result.struct_size = (uint32_t)sizeof result;
    r = find_landmarks(&list, needed, v, err);
    if (r == FM_OK)
        r = build_frame(mesh, v, &f, err);
    if (r == FM_OK) {
        w.mesh = mesh;
        w.frame = &f;
        w.side = fm__alloc(&a, side_size);
        w.removed = fm__calloc(&a, poly_size, 1);
        w.queue = fm__alloc(&a, poly_size * sizeof(uint32_t));
        if (!w.side || !w.removed || !w.queue)
            r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    }
    slit s;
    if (r == FM_OK && (flags & FM_PREPARE_MOUTH)) {
        /* Without lip_lower_mid the mouth line is one vertex: a closed slit, no gap. */
        uint32_t lower = v[LIP_LOWER] == UINT32_MAX ? v[LIP_UPPER] : v[LIP_LOWER];
        if (slit_init(&w, &s, v[MOUTH_R], v[MOUTH_L], v[LIP_UPPER], lower) != FM_OK)
            r = fm__fail(err, FM_ERR_DEGENERATE, FN ": the mouth corners coincide");
        else
            result.mouth_polygons_removed = open_slit(&w, &s);
    }
    for (int eye = 0; r == FM_OK && eye < 2 && (flags & FM_PREPARE_EYES); eye++) {
        /* Inner to outer corner: towards the subject's left for the left eye. */
        uint32_t inner = v[eye == 0 ? INNER_L : INNER_R], outer = v[eye == 0 ? OUTER_L : OUTER_R];
        uint32_t c0 = eye == 0 ? inner : outer, c1 = eye == 0 ? outer : inner;
        if (slit_init(&w, &s, c0, c1, v[eye == 0 ? LID_UPPER_L : LID_UPPER_R],
                      v[eye == 0 ? LID_LOWER_L : LID_LOWER_R]) != FM_OK)
            r = fm__fail(err, FM_ERR_DEGENERATE, FN ": the corners of the %s eye coincide",
                         eye == 0 ? "left" : "right");
        else
            result.eye_polygons_removed[eye] = open_slit(&w, &s);
    }
    uint32_t total = result.mouth_polygons_removed + result.eye_polygons_removed[0] +
                     result.eye_polygons_removed[1];
    if (r == FM_OK && mesh->polygon_count > 0 && total == mesh->polygon_count)
        r = fm__fail(err, FM_ERR_DEGENERATE,
                     FN ": every polygon closes the mouth or an eye: "
                        "nothing would be left");
    fm_mesh *copy = NULL;
    if (r == FM_OK)
        r = build_copy(mesh, w.removed, &list, d.allocator, &a, &copy, err);
    fm__free(&a, w.side, side_size);
    fm__free(&a, w.removed, poly_size);
    fm__free(&a, w.queue, poly_size * sizeof(uint32_t));
    fm__landmark_list_free(&a, &list);
    if (r != FM_OK)
        return r;
    if (info)
        fm__info_write(info, &result, sizeof result);
    *out = copy;
    fm__ok(err);
    return FM_OK;
}
