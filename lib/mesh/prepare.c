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
 * coincide has no gap: nothing is removed from either.
 *
 * A slit closed as one sheet (its mids the same vertex, or neighbours along the slit's line) is
 * cut instead: the line is the cheapest edge path from one corner through the mids to the
 * other (an edge costs its length plus its step across the slit, so the path keeps to edges
 * along the line, and it stays in a band about the corners' line). At each vertex of the path
 * strictly between the corners, the path's two edges split the polygons around it into
 * sectors, each above or below the line by its polygons' centroids; a vertex with sectors on
 * both sides gets a copy, which the sectors below take (by sector rather than by polygon, so
 * that a polygon straddling the line's continuation beside a corner stays with its lip). A
 * vertex whose polygons all lie on one side is open already. Two distinct mids count as
 * neighbours along the line only when
 * the path between them is hardly longer than their distance, so coincident copies of an open
 * mouth (the built-in face's) are never joined. All lengths are in units of the face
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
#define CUT_BAND 0.5     /* how far from the corners' line a cut's path may run */
/* An edge of the cut's path costs its length plus this times its step across the slit. */
#define ACROSS_COST 1.0
/* The path between two distinct mids may be this much longer than their distance. */
#define MID_DETOUR 1.5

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

/* ---------------------------------------------------------------------------------------------
 * Cutting a slit closed as one sheet */

typedef struct heap_item {
    double cost;
    uint32_t vertex;
} heap_item;

/* The cut's state, shared by the slits. */
typedef struct cutter {
    const fm_mesh *mesh;
    const frame *frame;
    const unsigned char *removed; /* per polygon: dropped by a strip */
    uint32_t *corner_vertex;      /* per corner: its vertex in the new mesh */
    uint32_t *copy_of;            /* per vertex: its copy, or UINT32_MAX */
    uint32_t *source;             /* per copy (added of them): the vertex it copies */
    uint32_t added;
    double *cost;         /* per vertex: cheapest cost from the leg's start */
    uint32_t *prev;       /* per vertex: where that cheapest way came from */
    unsigned char *state; /* per vertex: 0 not reached, 1 reached, 2 settled, 3 barred */
    heap_item *heap;      /* capacity: one item per directed edge and the start */
    uint32_t heap_count;
    uint32_t *path; /* the line, corner to corner (capacity vertex_count) */
    uint32_t path_count;
    double *line; /* (along, across) of each path vertex */
    /* Per polygon around one vertex (capacity: the most around any vertex): */
    uint32_t around_max;
    uint32_t *around, *parent; /* the polygons, their sectors' union-find */
    double *offset;            /* a sector's summed offset above the line */
    unsigned char *sector_below;
} cutter;

static void heap_push(cutter *c, double cost, uint32_t v)
{
    uint32_t i = c->heap_count++;
    while (i > 0 && c->heap[(i - 1) / 2].cost > cost) {
        c->heap[i] = c->heap[(i - 1) / 2];
        i = (i - 1) / 2;
    }
    c->heap[i].cost = cost;
    c->heap[i].vertex = v;
}

static heap_item heap_pop(cutter *c)
{
    heap_item top = c->heap[0], last = c->heap[--c->heap_count];
    uint32_t i = 0, n = c->heap_count;
    for (;;) {
        uint32_t k = 2 * i + 1;
        if (k >= n)
            break;
        if (k + 1 < n && c->heap[k + 1].cost < c->heap[k].cost)
            k++;
        if (!(c->heap[k].cost < last.cost))
            break;
        c->heap[i] = c->heap[k];
        i = k;
    }
    if (n > 0)
        c->heap[i] = last;
    return top;
}

/* 1 when vertex v lies where a cut's path may run: between the corners along the slit, within
 * CUT_BAND of their line. */
static int in_cut_band(const cutter *c, const slit *s, uint32_t v)
{
    double q[3];
    frame_coords(c->mesh, c->frame, v, q);
    double t = along_of(s, q), slack = ALONG_SLACK * s->width;
    return t >= s->along_min - slack && t <= s->along_max + slack &&
           fabs(across_of(s, q) - s->across_line) <= CUT_BAND * s->width;
}

/* Appends to the path the cheapest way from its last vertex to b, over vertices that are in the
 * band and not barred (the path so far, the slit's other waypoints). *length gets the way's
 * length. Returns 0 when b cannot be reached. */
static int cut_leg(cutter *c, const slit *s, uint32_t b, const uint32_t *barred, int barred_count,
                   double *length)
{
    const fm_mesh *m = c->mesh;
    uint32_t a = c->path[c->path_count - 1];
    memset(c->state, 0, m->vertex_count);
    for (uint32_t k = 0; k + 1 < c->path_count; k++)
        c->state[c->path[k]] = 3;
    for (int k = 0; k < barred_count; k++)
        if (barred[k] != a && barred[k] != b)
            c->state[barred[k]] = 3;
    c->heap_count = 0;
    c->cost[a] = 0.0;
    c->state[a] = 1;
    heap_push(c, 0.0, a);
    while (c->heap_count > 0 && c->state[b] != 2) {
        heap_item it = heap_pop(c);
        uint32_t v = it.vertex;
        if (c->state[v] == 2 || it.cost > c->cost[v])
            continue; /* an outdated entry */
        c->state[v] = 2;
        double qv[3];
        frame_coords(m, c->frame, v, qv);
        for (uint32_t j = m->vertex_polygon_first[v]; j < m->vertex_polygon_first[v + 1]; j++) {
            uint32_t p = m->vertex_polygons[j];
            if (c->removed[p])
                continue;
            uint32_t first = m->polygon_first[p], n = m->polygon_first[p + 1] - first;
            for (uint32_t k = 0; k < n; k++) {
                if (m->indices[first + k] != v)
                    continue;
                /* the corners before and after v: its edges in this polygon */
                uint32_t nb[2] = {m->indices[first + (k + n - 1) % n],
                                  m->indices[first + (k + 1) % n]};
                for (int e = 0; e < 2; e++) {
                    uint32_t w = nb[e];
                    if (c->state[w] >= 2 || !in_cut_band(c, s, w))
                        continue;
                    double qw[3];
                    frame_coords(m, c->frame, w, qw);
                    double d[3] = {qw[0] - qv[0], qw[1] - qv[1], qw[2] - qv[2]};
                    double cost = it.cost + sqrt(dot3(d, d)) +
                                  ACROSS_COST * fabs(across_of(s, qw) - across_of(s, qv));
                    if (c->state[w] == 0 || cost < c->cost[w]) {
                        c->state[w] = 1;
                        c->cost[w] = cost;
                        c->prev[w] = v;
                        heap_push(c, cost, w);
                    }
                }
            }
        }
    }
    if (c->state[b] != 2)
        return 0;
    /* Walk back from b, then reverse that stretch in place. */
    uint32_t start = c->path_count;
    *length = 0.0;
    for (uint32_t v = b; v != a; v = c->prev[v]) {
        double p[3], q[3];
        position(m, v, p);
        position(m, c->prev[v], q);
        for (int i = 0; i < 3; i++)
            p[i] -= q[i];
        *length += sqrt(dot3(p, p)) / c->frame->scale;
        c->path[c->path_count++] = v;
    }
    for (uint32_t i = start, j = c->path_count - 1; i < j; i++, j--) {
        uint32_t t = c->path[i];
        c->path[i] = c->path[j];
        c->path[j] = t;
    }
    return 1;
}

/* The line's across coordinate at `along`, on the path segment spanning it whose value is
 * nearest to `across` (the path may double back); the nearer end's beyond the path. */
static double line_at(const cutter *c, double along, double across)
{
    const double *l = c->line;
    double best = 0.0, best_d = HUGE_VAL;
    for (uint32_t k = 0; k + 1 < c->path_count; k++) {
        double a0 = l[2 * k], a1 = l[2 * k + 2];
        if (!((along >= a0 && along <= a1) || (along >= a1 && along <= a0)))
            continue;
        double t = a1 != a0 ? (along - a0) / (a1 - a0) : 0.5;
        double y = l[2 * k + 1] + t * (l[2 * k + 3] - l[2 * k + 1]);
        if (fabs(y - across) < best_d) {
            best_d = fabs(y - across);
            best = y;
        }
    }
    if (best_d < HUGE_VAL)
        return best;
    uint32_t last = c->path_count - 1;
    return fabs(along - l[0]) <= fabs(along - l[2 * last]) ? l[1] : l[2 * last + 1];
}

/* How far polygon p's centroid lies above the line at its place along (negative: below). */
static double above_line(const cutter *c, const slit *s, uint32_t p)
{
    const fm_mesh *m = c->mesh;
    double g[3] = {0, 0, 0};
    uint32_t first = m->polygon_first[p], n = m->polygon_first[p + 1] - first;
    for (uint32_t k = 0; k < n; k++) {
        double q[3];
        frame_coords(m, c->frame, m->indices[first + k], q);
        for (int i = 0; i < 3; i++)
            g[i] += q[i] / n;
    }
    double across = across_of(s, g);
    return across - line_at(c, along_of(s, g), across);
}

/* The corners before and after v in polygon p (its first corner at v). */
static void neighbours_in(const fm_mesh *m, uint32_t p, uint32_t v, uint32_t nb[2])
{
    uint32_t first = m->polygon_first[p], n = m->polygon_first[p + 1] - first, k = 0;
    while (m->indices[first + k] != v)
        k++;
    nb[0] = m->indices[first + (k + n - 1) % n];
    nb[1] = m->indices[first + (k + 1) % n];
}

static uint32_t find_root(uint32_t *parent, uint32_t i)
{
    while (parent[i] != i)
        i = parent[i] = parent[parent[i]];
    return i;
}

/* Splits the polygons around path vertex v (path neighbours a and b) into the sectors that the
 * path's edges bound: two polygons are in one sector when they share an edge at v other than
 * v-a and v-b. Each sector is above or below the line by the sum of its polygons' offsets, so
 * that a polygon which straddles the line's continuation (beside a corner) goes with its
 * sector. c->around gets the polygons, c->sector_below whether each one's sector is below;
 * returns how many polygons, with *above and *below set when some sector is. */
static uint32_t split_around(cutter *c, const slit *s, uint32_t v, uint32_t a, uint32_t b,
                             int *above, int *below)
{
    const fm_mesh *m = c->mesh;
    uint32_t n = 0;
    for (uint32_t j = m->vertex_polygon_first[v]; j < m->vertex_polygon_first[v + 1]; j++) {
        uint32_t p = m->vertex_polygons[j];
        if (!c->removed[p] && (n == 0 || c->around[n - 1] != p))
            c->around[n++] = p; /* ascending: a polygon twice at v comes twice in a row */
    }
    for (uint32_t i = 0; i < n; i++) {
        c->parent[i] = i;
        c->offset[i] = 0.0;
    }
    for (uint32_t i = 0; i < n; i++) {
        uint32_t ni[2];
        neighbours_in(m, c->around[i], v, ni);
        for (uint32_t j = i + 1; j < n; j++) {
            uint32_t nj[2];
            neighbours_in(m, c->around[j], v, nj);
            int shared = 0;
            for (int x = 0; x < 2; x++)
                for (int y = 0; y < 2; y++)
                    shared |= ni[x] == nj[y] && ni[x] != a && ni[x] != b;
            if (shared)
                c->parent[find_root(c->parent, i)] = find_root(c->parent, j);
        }
    }
    for (uint32_t i = 0; i < n; i++)
        c->offset[find_root(c->parent, i)] += above_line(c, s, c->around[i]);
    *above = *below = 0;
    for (uint32_t i = 0; i < n; i++) {
        c->sector_below[i] = c->offset[find_root(c->parent, i)] < 0.0;
        *below |= c->sector_below[i];
        *above |= !c->sector_below[i];
    }
    return n;
}

/* Cuts the slit if it is closed as one sheet; returns 0 or FM_ERR_OUT_OF_MEMORY. */
static fm_result cut_slit(cutter *c, const slit *s, const fm_allocator *a)
{
    const fm_mesh *m = c->mesh;
    double qu[3], ql[3];
    frame_coords(m, c->frame, s->upper, qu);
    frame_coords(m, c->frame, s->lower, ql);
    /* Waypoints: a corner, the mids in order along the slit, the other corner. */
    uint32_t way[4] = {s->corner[0], s->upper, s->lower, s->corner[1]};
    int ways = 4;
    if (s->upper == s->lower) {
        way[2] = way[3];
        ways = 3;
    } else if (along_of(s, ql) < along_of(s, qu)) {
        way[1] = s->lower;
        way[2] = s->upper;
    }
    for (int k = 1; k + 1 < ways; k++)
        if (way[k] == s->corner[0] || way[k] == s->corner[1])
            return FM_OK; /* a mid on a corner: no line between them */
    c->path[0] = way[0];
    c->path_count = 1;
    for (int k = 1; k < ways; k++) {
        double length;
        if (!cut_leg(c, s, way[k], way, ways, &length))
            return FM_OK;
        if (ways == 4 && k == 2) {
            double d[3] = {qu[0] - ql[0], qu[1] - ql[1], qu[2] - ql[2]};
            if (length > MID_DETOUR * sqrt(dot3(d, d)))
                return FM_OK; /* not neighbours on one line: the lips are apart */
        }
    }
    size_t line_size = (size_t)c->path_count * 2 * sizeof(double);
    c->line = fm__alloc(a, line_size);
    if (!c->line)
        return FM_ERR_OUT_OF_MEMORY;
    for (uint32_t k = 0; k < c->path_count; k++) {
        double q[3];
        frame_coords(m, c->frame, c->path[k], q);
        c->line[2 * k] = along_of(s, q);
        c->line[2 * k + 1] = across_of(s, q);
    }
    for (uint32_t k = 1; k + 1 < c->path_count; k++) {
        uint32_t v = c->path[k];
        if (c->copy_of[v] != UINT32_MAX)
            continue;
        int above, below;
        uint32_t n = split_around(c, s, v, c->path[k - 1], c->path[k + 1], &above, &below);
        if (!(above && below))
            continue; /* open here already */
        uint32_t copy = m->vertex_count + c->added;
        c->copy_of[v] = copy;
        c->source[c->added++] = v;
        for (uint32_t j = 0; j < n; j++) {
            uint32_t p = c->around[j];
            if (c->sector_below[j])
                for (uint32_t i = m->polygon_first[p]; i < m->polygon_first[p + 1]; i++)
                    if (m->indices[i] == v)
                        c->corner_vertex[i] = copy;
        }
    }
    fm__free(a, c->line, line_size);
    c->line = NULL;
    return FM_OK;
}

/* The mids lie on the slit's line rather than across a gap: the same vertex, touching across
 * it, or side by side along it. */
static int mids_on_line(const fm_mesh *m, const frame *f, const slit *s)
{
    if (s->upper == s->lower)
        return 1;
    double qu[3], ql[3];
    frame_coords(m, f, s->upper, qu);
    frame_coords(m, f, s->lower, ql);
    double across = fabs(across_of(s, qu) - across_of(s, ql));
    return across <= GAP_MIN * s->width || fabs(along_of(s, qu) - along_of(s, ql)) > across;
}

/* The new mesh: the kept polygons with their UVs, every vertex, group and merged landmark, and
 * the cut's copies (c->added of them, after the mesh's vertices) with their sources' positions,
 * groups and weights. */
static fm_result build_copy(const fm_mesh *m, const unsigned char *removed, const cutter *c,
                            const fm__landmark_list *list, const fm_allocator *given,
                            const fm_allocator *a, fm_mesh **out, fm_error *err)
{
    uint32_t added = c->added, vertices = m->vertex_count + added;
    size_t members = 0;
    for (uint32_t g = 0; g < m->group_count; g++)
        members += m->groups[g].count + added;
    size_t positions_size = (size_t)vertices * 3 * sizeof(float);
    size_t sizes_size = (size_t)(m->polygon_count ? m->polygon_count : 1) * sizeof(uint32_t);
    size_t indices_size = (size_t)(m->index_count ? m->index_count : 1) * sizeof(uint32_t);
    size_t uvs_size = m->corner_uvs ? (size_t)m->index_count * 2 * sizeof(float) : 0;
    size_t groups_size =
        (size_t)(m->group_count ? m->group_count : 1) * sizeof(fm_vertex_group_desc);
    size_t member_size = added && members ? members * sizeof(uint32_t) : 0;
    size_t source_size = added ? (size_t)vertices * sizeof(uint32_t) : 0;
    float *positions = fm__alloc(a, positions_size);
    uint32_t *sizes = fm__alloc(a, sizes_size);
    uint32_t *indices = fm__alloc(a, indices_size);
    float *uvs = uvs_size ? fm__alloc(a, uvs_size) : NULL;
    fm_vertex_group_desc *groups = fm__alloc(a, groups_size);
    uint32_t *member_v = member_size ? fm__alloc(a, member_size) : NULL;
    float *member_w = member_size ? fm__alloc(a, member_size) : NULL;
    uint32_t *source = source_size ? fm__alloc(a, source_size) : NULL;
    fm_result r = FM_OK;
    if (!positions || !sizes || !indices || (uvs_size && !uvs) || !groups ||
        (member_size && (!member_v || !member_w)) || (source_size && !source))
        r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    if (r == FM_OK) {
        for (uint32_t v = 0; v < vertices; v++) {
            uint32_t from = v < m->vertex_count ? v : c->source[v - m->vertex_count];
            positions[3 * (size_t)v] = m->x[from];
            positions[3 * (size_t)v + 1] = m->y[from];
            positions[3 * (size_t)v + 2] = m->z[from];
            if (source)
                source[v] = from;
        }
        uint32_t polygons = 0, corners = 0;
        for (uint32_t p = 0; p < m->polygon_count; p++) {
            if (removed[p])
                continue;
            for (uint32_t k = m->polygon_first[p]; k < m->polygon_first[p + 1]; k++) {
                indices[corners] = c->corner_vertex ? c->corner_vertex[k] : m->indices[k];
                if (uvs) {
                    uvs[2 * corners] = m->corner_uvs[2 * k];
                    uvs[2 * corners + 1] = m->corner_uvs[2 * k + 1];
                }
                corners++;
            }
            sizes[polygons++] = m->polygon_first[p + 1] - m->polygon_first[p];
        }
        size_t at = 0;
        for (uint32_t g = 0; g < m->group_count; g++) {
            const fm__group *src = &m->groups[g];
            groups[g].name = src->name;
            groups[g].vertices = src->vertices;
            groups[g].weights = src->weights;
            groups[g].count = src->count;
            if (!member_size)
                continue;
            /* The group's own members, then each copy whose source is one, with its weight:
             * the copies come after every input vertex, so the list stays ascending. */
            uint32_t n = src->count;
            memcpy(member_v + at, src->vertices, n * sizeof *member_v);
            memcpy(member_w + at, src->weights, n * sizeof *member_w);
            for (uint32_t k = 0; k < added; k++) {
                uint32_t i = fm__lower_bound(src->vertices, src->count, c->source[k]);
                if (i < src->count && src->vertices[i] == c->source[k]) {
                    member_v[at + n] = m->vertex_count + k;
                    member_w[at + n] = src->weights[i];
                    n++;
                }
            }
            groups[g].vertices = member_v + at;
            groups[g].weights = member_w + at;
            groups[g].count = n;
            at += n;
        }
        fm_mesh_desc d;
        fm_mesh_desc_default(&d);
        d.vertex_count = vertices;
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
        r = fm__mesh_create_with_source(&d, source, out, &inner);
        if (r != FM_OK)
            fm__fail_from(err, r, FN, &inner);
    }
    fm__free(a, positions, positions_size);
    fm__free(a, sizes, sizes_size);
    fm__free(a, indices, indices_size);
    fm__free(a, uvs, uvs_size);
    fm__free(a, groups, groups_size);
    fm__free(a, member_v, member_size);
    fm__free(a, member_w, member_size);
    fm__free(a, source, source_size);
    return r;
}

/* The cutter's arrays, made when a slit may need cutting. */
static size_t heap_capacity(const fm_mesh *m) { return 2 * (size_t)m->index_count + 1; }

static fm_result cutter_open(cutter *c, const fm_allocator *a)
{
    const fm_mesh *m = c->mesh;
    size_t n = m->vertex_count, corners = m->index_count ? m->index_count : 1;
    c->corner_vertex = fm__alloc(a, corners * sizeof(uint32_t));
    c->copy_of = fm__alloc(a, n * sizeof(uint32_t));
    c->source = fm__alloc(a, n * sizeof(uint32_t));
    c->cost = fm__alloc(a, n * sizeof(double));
    c->prev = fm__alloc(a, n * sizeof(uint32_t));
    c->state = fm__alloc(a, n);
    c->heap = fm__alloc(a, heap_capacity(m) * sizeof(heap_item));
    c->path = fm__alloc(a, n * sizeof(uint32_t));
    c->around_max = 1;
    for (uint32_t v = 0; v < m->vertex_count; v++) {
        uint32_t k = m->vertex_polygon_first[v + 1] - m->vertex_polygon_first[v];
        c->around_max = k > c->around_max ? k : c->around_max;
    }
    size_t k = c->around_max;
    c->around = fm__alloc(a, k * sizeof(uint32_t));
    c->parent = fm__alloc(a, k * sizeof(uint32_t));
    c->offset = fm__alloc(a, k * sizeof(double));
    c->sector_below = fm__alloc(a, k);
    if (!c->corner_vertex || !c->copy_of || !c->source || !c->cost || !c->prev || !c->state ||
        !c->heap || !c->path || !c->around || !c->parent || !c->offset || !c->sector_below)
        return FM_ERR_OUT_OF_MEMORY;
    if (m->index_count)
        memcpy(c->corner_vertex, m->indices, m->index_count * sizeof(uint32_t));
    memset(c->copy_of, 0xff, n * sizeof(uint32_t));
    return FM_OK;
}

static void cutter_close(cutter *c, const fm_allocator *a)
{
    const fm_mesh *m = c->mesh;
    size_t n = m->vertex_count, corners = m->index_count ? m->index_count : 1;
    fm__free(a, c->corner_vertex, corners * sizeof(uint32_t));
    fm__free(a, c->copy_of, n * sizeof(uint32_t));
    fm__free(a, c->source, n * sizeof(uint32_t));
    fm__free(a, c->cost, n * sizeof(double));
    fm__free(a, c->prev, n * sizeof(uint32_t));
    fm__free(a, c->state, n);
    fm__free(a, c->heap, heap_capacity(m) * sizeof(heap_item));
    fm__free(a, c->path, n * sizeof(uint32_t));
    size_t k = c->around_max;
    fm__free(a, c->around, k * sizeof(uint32_t));
    fm__free(a, c->parent, k * sizeof(uint32_t));
    fm__free(a, c->offset, k * sizeof(double));
    fm__free(a, c->sector_below, k);
}

/* Opens one slit: removes its strip, or cuts it when its mids lie on its line. */
static fm_result open_or_cut(walk *w, cutter *c, int *cutting, const slit *s, const fm_allocator *a,
                             uint32_t *removed)
{
    *removed = 0;
    if (!mids_on_line(w->mesh, w->frame, s)) {
        *removed = open_slit(w, s);
        return FM_OK;
    }
    if (!*cutting) {
        *cutting = 1;
        if (cutter_open(c, a) != FM_OK)
            return FM_ERR_OUT_OF_MEMORY;
    }
    return cut_slit(c, s, a);
}

/* The lower mid landmark follows its vertex to the copy that the lower side took. */
static void move_lower_mid(const cutter *c, fm__landmark_list *list, const char *name)
{
    for (uint32_t k = 0; k < list->count; k++)
        if (strcmp(list->items[k].name, name) == 0 &&
            c->copy_of[list->items[k].vertex] != UINT32_MAX)
            list->items[k].vertex = c->copy_of[list->items[k].vertex];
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
    cutter c;
    memset(&c, 0, sizeof c);
    int cutting = 0;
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
        c.mesh = mesh;
        c.frame = &f;
        c.removed = w.removed;
    }
    slit s;
    if (r == FM_OK && (flags & FM_PREPARE_MOUTH)) {
        /* Without lip_lower_mid the mouth line runs through the one mid: a closed slit. */
        uint32_t lower = v[LIP_LOWER] == UINT32_MAX ? v[LIP_UPPER] : v[LIP_LOWER];
        if (slit_init(&w, &s, v[MOUTH_R], v[MOUTH_L], v[LIP_UPPER], lower) != FM_OK)
            r = fm__fail(err, FM_ERR_DEGENERATE, FN ": the mouth corners coincide");
        else if (open_or_cut(&w, &c, &cutting, &s, &a, &result.mouth_polygons_removed) != FM_OK)
            r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    }
    for (int eye = 0; r == FM_OK && eye < 2 && (flags & FM_PREPARE_EYES); eye++) {
        /* Inner to outer corner: towards the subject's left for the left eye. */
        uint32_t inner = v[eye == 0 ? INNER_L : INNER_R], outer = v[eye == 0 ? OUTER_L : OUTER_R];
        uint32_t c0 = eye == 0 ? inner : outer, c1 = eye == 0 ? outer : inner;
        if (slit_init(&w, &s, c0, c1, v[eye == 0 ? LID_UPPER_L : LID_UPPER_R],
                      v[eye == 0 ? LID_LOWER_L : LID_LOWER_R]) != FM_OK)
            r = fm__fail(err, FM_ERR_DEGENERATE, FN ": the corners of the %s eye coincide",
                         eye == 0 ? "left" : "right");
        else if (open_or_cut(&w, &c, &cutting, &s, &a, &result.eye_polygons_removed[eye]) != FM_OK)
            r = fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    }
    uint32_t total = result.mouth_polygons_removed + result.eye_polygons_removed[0] +
                     result.eye_polygons_removed[1];
    if (r == FM_OK && mesh->polygon_count > 0 && total == mesh->polygon_count)
        r = fm__fail(err, FM_ERR_DEGENERATE,
                     FN ": every polygon closes the mouth or an eye: "
                        "nothing would be left");
    if (r == FM_OK && c.added > 0) {
        move_lower_mid(&c, &list, "lip_lower_mid");
        move_lower_mid(&c, &list, "eyelid_lower_mid_l");
        move_lower_mid(&c, &list, "eyelid_lower_mid_r");
    }
    result.vertices_added = c.added;
    fm_mesh *copy = NULL;
    if (r == FM_OK)
        r = build_copy(mesh, w.removed, &c, &list, d.allocator, &a, &copy, err);
    if (cutting)
        cutter_close(&c, &a);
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
