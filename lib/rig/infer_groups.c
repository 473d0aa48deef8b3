/* Vertex groups inferred from a face's landmarks and surface (infer_groups.h).
 *
 * Everything is measured in the face frame, in eye distances: the frame coordinates q = (l, u, f)
 * of every vertex, and surface (geodesic) distances along the polygon edges wherever a group must
 * not cross the mouth or a lid slit. The formulas generalise the groups the built-in face paints
 * for itself (lib/mesh/builtin_face.c): its mouth line, jaw line, lip rows and lid weights, with
 * its metres turned into eye distances. Left and right come only from the landmark names. */
#include <math.h>
#include <string.h>

#include "block.h"
#include "constants.h"
#include "error.h"
#include "infer_groups.h"

/* ---- sizes, in eye distances --------------------------------------------------------------- */

#define SIDE_WIDTH 0.04       /* the left/right step across the mid-plane */
#define LIP_DEPTH 0.18        /* how far a lip reaches from the mouth slit */
#define JAW_RAMP 0.1875       /* below the lower lip, the jaw weight reaches 1 over this */
#define JAW_LINE_SLOPE 0.45   /* beside the mouth the jaw line rises toward the jaw angle */
#define JAW_LINE_BAND 0.078   /* the width of the fade across it at the corner */
#define JAW_PIVOT_BACK 1.56   /* the jaw joint lies this far behind the nose tip */
#define JAW_BACK_FADE 0.2     /* nothing behind the joint, all from this far in front of it */
#define NECK_TOP 0.3          /* the jaw fades out from this far under the chin ... */
#define NECK_FADE 0.5         /* ... over this */
#define LID_FADE 0.25         /* the upper lid's weights fade to 0 this far above its margin */
#define LOWER_LID_DEPTH 0.17  /* the lower lid: this far below its margin */
#define MARGIN_FREE_UP 0.25   /* skin_but_lid_margins rises to 1 this far above a margin */
#define MARGIN_FREE_DOWN 0.25 /* and as far below */
#define EYEBALL_REACH 0.6     /* an eyeball lies within this of its eye's centre */
#define EYEBALL_RADIUS 0.19   /* where the lid's axis is first looked for */
#define NO_LID_GAP 0.01       /* margins closer than this everywhere: no lid to close */
#define LID_GAP_WARN 0.1      /* a closed gap past this share of the rest gap is reported */
#define LID_FIT_GAP 0.05      /* a rotation leaving more than this gets the lid's corrective */
#define LIPS_APART 0.02       /* lips further apart than this at rest get the seal muscles */
/* Looking for a slit's contour, an edge inside the surface costs this many times its length, so
 * that the path keeps to the slit's boundary edges where the mesh has them. */
#define INTERIOR_EDGE_COST 4.0

#define NONE UINT32_MAX
#define DONE (UINT32_MAX - 1u) /* heap position of a settled vertex */

static double smooth01(double t)
{
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return t * t * (3.0 - 2.0 * t);
}

static double clamp01(double t) { return t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t); }

/* A linear muscle's falloff (formula.h) in double. */
static double falloff(double d, double radius)
{
    double c = cos(0.5 * FM_PI * d / radius);
    return d < radius ? c * c : 0.0;
}

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* ---- the groups ---------------------------------------------------------------------------- */

enum {
    G_SKIN,
    G_EYEBALL_L,
    G_EYEBALL_R,
    G_LIPS_UPPER,
    G_LIPS_LOWER,
    G_JAW,
    G_MAXILLA,
    G_EYELID_UPPER_L,
    G_EYELID_UPPER_R,
    G_EYELID_LOWER_L,
    G_EYELID_LOWER_R,
    G_LID_FREE,
    G_SIDED, /* skin_l, skin_r, maxilla_l, ... in MASKS order, left then right */
    G_LIP_SEAL_UPPER = G_SIDED + 8,
    G_LIP_SEAL_LOWER,
    G_EYELID_FIT_L,
    G_EYELID_FIT_R,
    G_JAW_BONE,    /* the jaw rotation's weights: jaw, with the parts inside that follow it */
    G_TEETH_LOWER, /* read only, never inferred: what jaw_bone adds to the jaw */
    G_TONGUE,
    G_COUNT
};

static const char *const GROUP_NAMES[G_COUNT] = {
    "skin",
    "eyeball_l",
    "eyeball_r",
    "lips_upper",
    "lips_lower",
    "jaw",
    "maxilla",
    "eyelid_upper_l",
    "eyelid_upper_r",
    "eyelid_lower_l",
    "eyelid_lower_r",
    "skin_but_lid_margins",
    "skin_l",
    "skin_r",
    "maxilla_l",
    "maxilla_r",
    "jaw_l",
    "jaw_r",
    "skin_but_lid_margins_l",
    "skin_but_lid_margins_r",
    "lip_seal_upper",
    "lip_seal_lower",
    "eyelid_fit_l",
    "eyelid_fit_r",
    "jaw_bone",
    "teeth_lower",
    "tongue",
};

/* The masks that get sided forms, in the order of the G_SIDED names. */
static const int MASKS[4] = {G_SKIN, G_MAXILLA, G_JAW, G_LID_FREE};

/* ---- the working state --------------------------------------------------------------------- */

/* A slit contour or lid margin: a path of vertices from one corner through a mid to the other. */
typedef struct contour {
    uint32_t *v;
    uint32_t count; /* 0: not found */
    uint32_t mid;   /* index of the mid vertex in v */
} contour;

typedef struct infer {
    const fm_mesh *mesh;
    const fm__face_frame *frame;
    const fm__face_landmarks *lm;
    uint32_t n;
    double *q; /* 3 n frame coordinates */
    /* Edges: the neighbours of v are nb[nb_first[v] .. nb_first[v + 1]); nb_boundary marks an
     * edge that only one polygon uses (a slit's or the surface's edge). */
    uint32_t *nb_first, *nb, *fill;
    unsigned char *nb_boundary;
    double *nb_length; /* the edge's length in eye distances */
    /* Dijkstra */
    uint32_t *heap, *heap_pos, *prev, heap_size;
    double *dist;
    unsigned char *blocked;
    uint32_t *component, *stack;
    uint32_t *path;              /* room for one path */
    contour lip[2];              /* upper, lower */
    contour lid[2][2];           /* [eye][upper, lower] */
    double *g_lip[2];            /* surface distance from each lip contour's inner vertices */
    double *g_lid[2][2];         /* [eye][upper, lower] from each margin's inner vertices */
    double *g_margins;           /* from every margin vertex of both eyes, corners included */
    double *lid_weight[2];       /* per vertex of the upper margin */
    double *fit_need[2];         /* per upper margin vertex: the corrective's pull on it */
    double *partner;             /* 3 per upper margin vertex: its lower partner (refit_lid) */
    double lid_rest_gap[2];      /* the widest gap between the margins at rest */
    /* The lip seal, per lip: the slit's side (vertices, and what each needs to meet the other
     * lip), and each vertex's need. */
    uint32_t *slit[2], slit_count[2];
    double *slit_need[2], *seal_need[2];
    float *w[G_COUNT];           /* dense weights */
    unsigned char have[G_COUNT]; /* the mesh has the group */
    unsigned char emit[G_COUNT]; /* the group goes out */
} infer;

static void plan_scratch(fm__layout *l, infer *g, uint32_t n, size_t neighbours)
{
    FM_LAYOUT_TAKE(l, g->q, 3 * (size_t)n);
    FM_LAYOUT_TAKE(l, g->nb_first, (size_t)n + 1);
    FM_LAYOUT_TAKE(l, g->nb, neighbours);
    FM_LAYOUT_TAKE(l, g->fill, n);
    FM_LAYOUT_TAKE(l, g->nb_boundary, neighbours);
    FM_LAYOUT_TAKE(l, g->nb_length, neighbours);
    FM_LAYOUT_TAKE(l, g->heap, n);
    FM_LAYOUT_TAKE(l, g->heap_pos, n);
    FM_LAYOUT_TAKE(l, g->prev, n);
    FM_LAYOUT_TAKE(l, g->dist, n);
    FM_LAYOUT_TAKE(l, g->blocked, n);
    FM_LAYOUT_TAKE(l, g->component, n);
    FM_LAYOUT_TAKE(l, g->stack, n);
    FM_LAYOUT_TAKE(l, g->path, n);
    for (int k = 0; k < 2; k++) {
        FM_LAYOUT_TAKE(l, g->lip[k].v, n);
        FM_LAYOUT_TAKE(l, g->g_lip[k], n);
        FM_LAYOUT_TAKE(l, g->lid_weight[k], n);
        FM_LAYOUT_TAKE(l, g->fit_need[k], n);
        if (k == 0)
            FM_LAYOUT_TAKE(l, g->partner, 3 * (size_t)n);
        FM_LAYOUT_TAKE(l, g->slit[k], (size_t)n + 2);
        FM_LAYOUT_TAKE(l, g->slit_need[k], (size_t)n + 2);
        FM_LAYOUT_TAKE(l, g->seal_need[k], n);
        for (int m = 0; m < 2; m++) {
            FM_LAYOUT_TAKE(l, g->lid[k][m].v, n);
            FM_LAYOUT_TAKE(l, g->g_lid[k][m], n);
        }
    }
    FM_LAYOUT_TAKE(l, g->g_margins, n);
    for (int k = 0; k < G_COUNT; k++)
        FM_LAYOUT_TAKE(l, g->w[k], n);
}

static const double *at(const infer *g, uint32_t v) { return &g->q[3 * (size_t)v]; }

static double distance(const infer *g, uint32_t a, uint32_t b)
{
    const double *p = at(g, a), *r = at(g, b);
    double d[3] = {p[0] - r[0], p[1] - r[1], p[2] - r[2]};
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}

/* The landmark's vertex, NONE for an inferred point. */
static uint32_t lm_vertex(const infer *g, fm__landmark_id id)
{
    uint32_t v = g->lm->vertex[id];
    return v < g->n ? v : NONE;
}

/* ---- edges --------------------------------------------------------------------------------- */

/* Every polygon edge once per vertex end, with whether a single polygon uses it: each polygon
 * lists a neighbour of v once as the corner before v or after it, so a neighbour met once is on
 * a boundary. */
static void build_edges(infer *g)
{
    const fm_mesh *m = g->mesh;
    for (uint32_t v = 0; v <= g->n; v++)
        g->nb_first[v] = 2 * m->vertex_polygon_first[v];
    for (uint32_t v = 0; v < g->n; v++)
        g->fill[v] = g->nb_first[v];
    for (uint32_t p = 0; p < m->polygon_count; p++) {
        uint32_t first = m->polygon_first[p], k = m->polygon_first[p + 1] - first;
        const uint32_t *c = &m->indices[first];
        for (uint32_t i = 0; i < k; i++) {
            uint32_t v = c[i], before = c[(i + k - 1) % k], after = c[(i + 1) % k];
            if (before != v)
                g->nb[g->fill[v]++] = before;
            if (after != v)
                g->nb[g->fill[v]++] = after;
        }
    }
    /* Sort each vertex's few neighbours, then keep each once (in place: the lists only shrink). */
    uint32_t out = 0;
    for (uint32_t v = 0; v < g->n; v++) {
        uint32_t begin = g->nb_first[v], end = g->fill[v];
        for (uint32_t i = begin + 1; i < end; i++) {
            uint32_t x = g->nb[i], j = i;
            for (; j > begin && g->nb[j - 1] > x; j--)
                g->nb[j] = g->nb[j - 1];
            g->nb[j] = x;
        }
        g->nb_first[v] = out;
        for (uint32_t i = begin; i < end;) {
            uint32_t j = i + 1;
            while (j < end && g->nb[j] == g->nb[i])
                j++;
            g->nb[out] = g->nb[i];
            g->nb_boundary[out] = j - i == 1;
            g->nb_length[out] = distance(g, v, g->nb[i]);
            out++;
            i = j;
        }
    }
    g->nb_first[g->n] = out;
}

/* Edge-connected components (component[v]: the lowest vertex of v's). */
static void build_components(infer *g)
{
    for (uint32_t v = 0; v < g->n; v++)
        g->component[v] = NONE;
    for (uint32_t s = 0; s < g->n; s++) {
        if (g->component[s] != NONE)
            continue;
        uint32_t top = 0;
        g->component[s] = s;
        g->stack[top++] = s;
        while (top > 0) {
            uint32_t v = g->stack[--top];
            for (uint32_t e = g->nb_first[v]; e < g->nb_first[v + 1]; e++)
                if (g->component[g->nb[e]] == NONE) {
                    g->component[g->nb[e]] = s;
                    g->stack[top++] = g->nb[e];
                }
        }
    }
}

/* ---- surface distances --------------------------------------------------------------------- */

static void heap_swap(infer *g, uint32_t i, uint32_t j)
{
    uint32_t a = g->heap[i], b = g->heap[j];
    g->heap[i] = b;
    g->heap[j] = a;
    g->heap_pos[b] = i;
    g->heap_pos[a] = j;
}

static void heap_up(infer *g, uint32_t i, const double *d)
{
    while (i > 0) {
        uint32_t parent = (i - 1) / 2;
        if (!(d[g->heap[i]] < d[g->heap[parent]]))
            break;
        heap_swap(g, i, parent);
        i = parent;
    }
}

static uint32_t heap_pop(infer *g, const double *d)
{
    uint32_t top = g->heap[0];
    g->heap_pos[top] = DONE;
    if (--g->heap_size > 0) {
        g->heap[0] = g->heap[g->heap_size];
        g->heap_pos[g->heap[0]] = 0;
        uint32_t i = 0;
        for (;;) {
            uint32_t l = 2 * i + 1, r = l + 1, best = i;
            if (l < g->heap_size && d[g->heap[l]] < d[g->heap[best]])
                best = l;
            if (r < g->heap_size && d[g->heap[r]] < d[g->heap[best]])
                best = r;
            if (best == i)
                break;
            heap_swap(g, i, best);
            i = best;
        }
    }
    return top;
}

/* Surface distances from the sources into out (HUGE_VAL where not reached), never entering a
 * blocked vertex (g->blocked; a source is never blocked). An edge costs its length, times
 * `interior` when two polygons share it. Stops once `target` is settled (NONE: never); g->prev
 * holds each reached vertex's predecessor. */
static void geodesic(infer *g, const uint32_t *sources, uint32_t count, double interior,
                     uint32_t target, double *out)
{
    for (uint32_t v = 0; v < g->n; v++) {
        out[v] = HUGE_VAL;
        g->heap_pos[v] = NONE;
        g->prev[v] = NONE;
    }
    g->heap_size = 0;
    for (uint32_t i = 0; i < count; i++) {
        uint32_t s = sources[i];
        if (g->heap_pos[s] != NONE)
            continue;
        out[s] = 0.0;
        g->heap[g->heap_size] = s;
        g->heap_pos[s] = g->heap_size++;
    }
    while (g->heap_size > 0) {
        uint32_t v = heap_pop(g, out);
        if (v == target)
            return;
        for (uint32_t e = g->nb_first[v]; e < g->nb_first[v + 1]; e++) {
            uint32_t w = g->nb[e];
            if (g->heap_pos[w] == DONE || g->blocked[w])
                continue;
            double d = out[v] + g->nb_length[e] * (g->nb_boundary[e] ? 1.0 : interior);
            if (!(d < out[w]))
                continue;
            out[w] = d;
            g->prev[w] = v;
            if (g->heap_pos[w] == NONE) {
                g->heap[g->heap_size] = w;
                g->heap_pos[w] = g->heap_size++;
            }
            heap_up(g, g->heap_pos[w], out);
        }
    }
}

/* The shortest path a -> b avoiding blocked vertices, into out (a first); its length in
 * vertices, 0 when b cannot be reached. */
static uint32_t shortest_path(infer *g, uint32_t a, uint32_t b, uint32_t *out)
{
    if (g->blocked[b])
        return 0;
    geodesic(g, &a, 1, INTERIOR_EDGE_COST, b, g->dist);
    if (g->dist[b] == HUGE_VAL)
        return 0;
    uint32_t count = 0;
    for (uint32_t v = b; v != NONE; v = g->prev[v])
        count++;
    uint32_t i = count;
    for (uint32_t v = b; v != NONE; v = g->prev[v])
        out[--i] = v;
    return count;
}

/* The contour from corner a through the mid m to corner b, avoiding blocked vertices; the
 * second half also avoids the first. c->count is 0 when there is none. */
static void find_contour(infer *g, uint32_t a, uint32_t m, uint32_t b, contour *c)
{
    c->count = 0;
    if (a == NONE || m == NONE || b == NONE || a == m || m == b || a == b || g->blocked[a] ||
        g->blocked[m])
        return;
    uint32_t first = shortest_path(g, a, m, c->v);
    if (first == 0)
        return;
    for (uint32_t i = 0; i + 1 < first; i++)
        g->blocked[c->v[i]] = 1;
    uint32_t second = shortest_path(g, m, b, g->path);
    for (uint32_t i = 0; i + 1 < first; i++)
        g->blocked[c->v[i]] = 0;
    if (second == 0)
        return;
    memcpy(c->v + first, g->path + 1, (second - 1) * sizeof *c->v);
    c->mid = first - 1;
    c->count = first + second - 1;
}

/* Sets blocked on a contour's inner vertices (not its corners) to `value`. */
static void block_inner(infer *g, const contour *c, unsigned char value)
{
    for (uint32_t i = 1; i + 1 < c->count; i++)
        g->blocked[c->v[i]] = value;
}

/* Distances from the inner vertices of contour `from` (corners: from all of them), not crossing
 * the inner vertices of `other` (the opposite side of the slit). */
static void distance_from(infer *g, const contour *from, const contour *other, int corners,
                          double *out)
{
    if (from->count < 3) {
        for (uint32_t v = 0; v < g->n; v++)
            out[v] = HUGE_VAL;
        return;
    }
    if (other)
        block_inner(g, other, 1);
    if (corners)
        geodesic(g, from->v, from->count, 1.0, NONE, out);
    else
        geodesic(g, from->v + 1, from->count - 2, 1.0, NONE, out);
    if (other)
        block_inner(g, other, 0);
}

/* ---- lids ---------------------------------------------------------------------------------- */

/* The point of the lower margin that the upper margin's vertex p can reach by a turn about the
 * left axis: the point of the lower path at the same l (the one nearest p when the path crosses
 * that l more than once), else the lower vertex nearest p. With `where`, the point as the
 * vertices low->v[where[0]] and [where[1]] and the fraction *frac of the way between them. */
static void lid_partner_at(const infer *g, const double p[3], const contour *low, double out[3],
                           uint32_t where[2], double *frac)
{
    double best = HUGE_VAL;
    for (uint32_t j = 0; j + 1 < low->count; j++) {
        const double *a = at(g, low->v[j]), *b = at(g, low->v[j + 1]);
        double lo = fmin(a[0], b[0]), hi = fmax(a[0], b[0]);
        if (p[0] < lo || p[0] > hi)
            continue;
        double t = hi > lo ? (p[0] - a[0]) / (b[0] - a[0]) : 0.0, c[3], d = 0.0;
        for (int k = 0; k < 3; k++) {
            c[k] = a[k] + t * (b[k] - a[k]);
            d += (c[k] - p[k]) * (c[k] - p[k]);
        }
        if (d < best) {
            best = d;
            memcpy(out, c, sizeof c);
            if (where) {
                where[0] = j;
                where[1] = j + 1;
                *frac = t;
            }
        }
    }
    if (best < HUGE_VAL)
        return;
    for (uint32_t j = 0; j < low->count; j++) {
        const double *a = at(g, low->v[j]);
        double d = (a[0] - p[0]) * (a[0] - p[0]) + (a[1] - p[1]) * (a[1] - p[1]) +
                   (a[2] - p[2]) * (a[2] - p[2]);
        if (d < best) {
            best = d;
            memcpy(out, a, 3 * sizeof *out);
            if (where) {
                where[0] = where[1] = j;
                *frac = 0.0;
            }
        }
    }
}

static void lid_partner(const infer *g, const double p[3], const contour *low, double out[3])
{
    lid_partner_at(g, p, low, out, NULL, NULL);
}

/* The angle (about +l, so that a positive one turns the point down in front) that takes (u, f)
 * a onto b's direction seen from the centre c. */
static double lid_angle(const double c[2], const double a[3], const double b[3])
{
    double t = atan2(a[1] - c[0], a[2] - c[1]) - atan2(b[1] - c[0], b[2] - c[1]);
    if (t > FM_PI)
        t -= 2.0 * FM_PI;
    if (t < -FM_PI)
        t += 2.0 * FM_PI;
    return t;
}

/* The sum of squared radial mismatches r_i = |p_i - C| - |q_i - C| over the upper margin's
 * inner vertices and their partners, about the centre c = (u, f); with jj and jr, also the
 * normal equations' J^T J (3: 00, 01, 11) and J^T r. */
static double lid_cost(const infer *g, const contour *up, const contour *low, const double c[2],
                       double jj[3], double jr[2])
{
    double cost = 0.0;
    if (jj) {
        jj[0] = jj[1] = jj[2] = jr[0] = jr[1] = 0.0;
    }
    for (uint32_t i = 1; i + 1 < up->count; i++) {
        const double *p = at(g, up->v[i]);
        double q[3];
        lid_partner(g, p, low, q);
        double pu = p[1] - c[0], pf = p[2] - c[1], qu = q[1] - c[0], qf = q[2] - c[1];
        double rp = sqrt(pu * pu + pf * pf), rq = sqrt(qu * qu + qf * qf);
        if (rp < 1e-9 || rq < 1e-9)
            continue;
        double r = rp - rq;
        cost += r * r;
        if (jj) {
            double j0 = -pu / rp + qu / rq, j1 = -pf / rp + qf / rq;
            jj[0] += j0 * j0;
            jj[1] += j0 * j1;
            jj[2] += j1 * j1;
            jr[0] += j0 * r;
            jr[1] += j1 * r;
        }
    }
    return cost;
}

/* The lid axis's starting centre (u, f): u between the corners, an eyeball's radius (12 mm of
 * 63) behind the lid mids. Not the centre the two mids alone give: that one is as loose along f
 * as the fit, and float rounding would move it. */
static void lid_start(const infer *g, int e, double c[2])
{
    const contour *up = &g->lid[e][0], *low = &g->lid[e][1];
    const double *inner = at(g, up->v[0]), *outer = at(g, up->v[up->count - 1]);
    const double *um = at(g, up->v[up->mid]), *lm = at(g, low->v[low->mid]);
    c[0] = 0.5 * (inner[1] + outer[1]);
    c[1] = 0.5 * (um[2] + lm[2]) - EYEBALL_RADIUS;
}

/* Fits the rotation that closes the upper lid of eye `e` (design section 4): the axis along l
 * through a centre in the eye's (u, f) plane at equal distance from each upper margin vertex
 * and its lower partner (Gauss-Newton from the centre the lid mids give), then each upper margin
 * vertex's weight = its angle / the mid's. Returns 0 when there is no lid to close. */
static int fit_lid(infer *g, int e, const fm__face_frame *frame, fm__lid_fit *fit)
{
    const contour *up = &g->lid[e][0], *low = &g->lid[e][1];
    double *weight = g->lid_weight[e];
    memset(fit, 0, sizeof *fit);
    if (up->count < 3 || low->count < 3)
        return 0;
    uint32_t n = up->count;
    /* The partners are found again where needed: a few dozen vertices, each a short scan. */
    double rest_gap = 0.0;
    for (uint32_t i = 1; i + 1 < n; i++) {
        const double *p = at(g, up->v[i]);
        double q[3];
        lid_partner(g, p, low, q);
        rest_gap =
            fmax(rest_gap, sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                                (p[2] - q[2]) * (p[2] - q[2])));
    }
    if (!(rest_gap >= NO_LID_GAP))
        return 0;
    const double *um = at(g, up->v[up->mid]);
    double c[2];
    lid_start(g, e, c);
    /* Levenberg-Marquardt on r_i = |p_i - C| - |q_i - C|. The pairs' bisectors all but meet in
     * the lid's axis but are nearly parallel (the margins lie in front of it), so the sum is
     * stiff across them and nearly flat along them: a pull of weight `hold` back to the start
     * keeps the centre there along the flat direction, where float rounding alone would move
     * it, and leaves the stiff one to the fit. */
    const double start[2] = {c[0], c[1]};
    double jj[3], jr[2];
    lid_cost(g, up, low, c, jj, jr);
    double hold = 1e-2 * (jj[0] + jj[2]), damping = 1e-3;
    double cost = lid_cost(g, up, low, c, NULL, NULL);
    for (int iter = 0; iter < 100 && hold > 0.0; iter++) {
        lid_cost(g, up, low, c, jj, jr);
        jr[0] += hold * (c[0] - start[0]);
        jr[1] += hold * (c[1] - start[1]);
        double a = jj[0] + hold * (1.0 + damping), b = jj[1], d = jj[2] + hold * (1.0 + damping);
        double det = a * d - b * b;
        if (!(det > 0.0))
            break;
        double s0 = -(d * jr[0] - b * jr[1]) / det, s1 = -(a * jr[1] - b * jr[0]) / det;
        double len = sqrt(s0 * s0 + s1 * s1);
        if (len > 0.1) { /* no wild steps: the centre stays near the eye */
            s0 *= 0.1 / len;
            s1 *= 0.1 / len;
        }
        double next[2] = {c[0] + s0, c[1] + s1};
        double next_cost = lid_cost(g, up, low, next, NULL, NULL) +
                           hold * ((next[0] - start[0]) * (next[0] - start[0]) +
                                   (next[1] - start[1]) * (next[1] - start[1]));
        if (next_cost <= cost) {
            c[0] = next[0];
            c[1] = next[1];
            cost = next_cost;
            damping = fmax(damping * 0.1, 1e-12);
        } else {
            damping *= 10.0;
        }
        if (len < 1e-13 || damping > 1e6)
            break;
    }
    double mid_partner[3], frac = 0.0;
    uint32_t where[2] = {0, 0};
    lid_partner_at(g, um, low, mid_partner, where, &frac);
    fit->mid_partner[0] = low->v[where[0]];
    fit->mid_partner[1] = low->v[where[1]];
    fit->mid_partner_frac = frac;
    double closure = lid_angle(c, um, mid_partner);
    if (!(closure > 1e-3) || !isfinite(c[0]) || !isfinite(c[1]))
        return 0;
    /* Weights, and the gap that remains when the lid turns by its weight times the closure. */
    double worst = 0.0;
    weight[0] = weight[n - 1] = 0.0;
    for (uint32_t i = 1; i + 1 < n; i++) {
        const double *p = at(g, up->v[i]);
        double q[3];
        lid_partner(g, p, low, q);
        double w = clamp01(lid_angle(c, p, q) / closure);
        weight[i] = i == up->mid ? 1.0 : w;
        double t = weight[i] * closure, pu = p[1] - c[0], pf = p[2] - c[1];
        double ru = c[0] + pu * cos(t) - pf * sin(t), rf = c[1] + pu * sin(t) + pf * cos(t);
        double gap = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (ru - q[1]) * (ru - q[1]) +
                          (rf - q[2]) * (rf - q[2]));
        worst = fmax(worst, gap);
    }
    g->lid_rest_gap[e] = rest_gap;
    double pivot[3] = {um[0], c[0], c[1]};
    fm__frame_world(frame, pivot, fit->pivot);
    memcpy(fit->axis, frame->axis[0], sizeof fit->axis);
    fit->closure = closure;
    fit->closed_gap = fmin(1.0, worst / rest_gap);
    fit->valid = 1;
    return 1;
}

/* An upper lid value at frame point p, before the fade: the margin's `weight` (one per margin
 * vertex) interpolated along l (the segment whose point at p's l is nearest p), 0 beyond the
 * corners. */
static double lid_profile(const infer *g, int e, const double *weight, const double p[3])
{
    const contour *up = &g->lid[e][0];
    double best = HUGE_VAL, w = 0.0;
    for (uint32_t j = 0; j + 1 < up->count; j++) {
        const double *a = at(g, up->v[j]), *b = at(g, up->v[j + 1]);
        double lo = fmin(a[0], b[0]), hi = fmax(a[0], b[0]);
        if (p[0] < lo || p[0] > hi)
            continue;
        double t = hi > lo ? (p[0] - a[0]) / (b[0] - a[0]) : 0.0;
        double du = a[1] + t * (b[1] - a[1]) - p[1], df = a[2] + t * (b[2] - a[2]) - p[2];
        double d = du * du + df * df;
        if (d < best) {
            best = d;
            w = weight[j] + t * (weight[j + 1] - weight[j]);
        }
    }
    return w;
}

/* The upper lid's fade above its margin, t = distance / LID_FADE: falling as fast as the
 * built-in face's rows do at the margin (slope -1), flat at t = 1 so the lid folds smoothly. */
static double lid_fade(double t)
{
    t = clamp01(t);
    return (1.0 - t) * (1.0 - t * t);
}

/* ---- the lid's corrective ------------------------------------------------------------------ */

/* Where one rotation cannot lay the upper margin on the lower one, the rotation and a linear
 * pull together can: for a centre c of the axis and a pull direction u (both in the (u, f)
 * plane, the axis along l), each upper margin vertex p turns by its own angle onto the point of
 * its circle about c that the line from its partner q back along u meets, x = q - n u with the
 * least n >= 0 (the rotation does what it can, the pull the rest); where the line misses the
 * circle, to the circle's point nearest the line. The closure is the largest angle, each
 * vertex's weight its angle over it. */
typedef struct lid_move {
    double worst; /* the widest gap left, eye distances */
    double pull;  /* the largest n */
    double closure;
} lid_move;

#define LID_TURN_MAX (0.75 * FM_PI) /* no margin vertex turns further than this */
#define FIT_DIRECTIONS 720          /* pull directions tried, a half degree apart */
#define FIT_PULL_COST 0.1           /* the pull's weight against the gap in the choice */

/* The move of margin vertex p onto partner q about centre c with pull u: its angle *t, its
 * pull *n, and the gap left (the l offset included). */
static double lid_vertex_move(const double c[2], const double u[2], const double p[3],
                              const double q[3], double *t, double *n)
{
    double pu = p[1] - c[0], pf = p[2] - c[1], rho = sqrt(pu * pu + pf * pf);
    double a[2] = {q[1] - c[0], q[2] - c[1]}, b = a[0] * u[0] + a[1] * u[1];
    double disc = b * b - (a[0] * a[0] + a[1] * a[1]) + rho * rho, gap = 0.0, x[2];
    *n = -1.0;
    if (disc >= 0.0) {
        double root = sqrt(disc);
        *n = b - root >= 0.0 ? b - root : b + root;
    }
    if (*n < 0.0) { /* the line misses the circle on the ray: its nearest point */
        *n = fmax(0.0, b);
        x[0] = a[0] - *n * u[0];
        x[1] = a[1] - *n * u[1];
        gap = fabs(sqrt(x[0] * x[0] + x[1] * x[1]) - rho);
    } else {
        x[0] = a[0] - *n * u[0];
        x[1] = a[1] - *n * u[1];
    }
    double angle = atan2(pu, pf) - atan2(x[0], x[1]);
    if (angle > FM_PI)
        angle -= 2.0 * FM_PI;
    if (angle < -FM_PI)
        angle += 2.0 * FM_PI;
    if (angle < 0.0 || angle > LID_TURN_MAX) { /* the lid turns down, and not over the eye */
        angle = angle < 0.0 ? 0.0 : LID_TURN_MAX;
        double ru = c[0] + pu * cos(angle) - pf * sin(angle);
        double rf = c[1] + pu * sin(angle) + pf * cos(angle);
        double d[2] = {q[1] - ru, q[2] - rf};
        *n = fmax(0.0, d[0] * u[0] + d[1] * u[1]);
        double e[2] = {d[0] - *n * u[0], d[1] - *n * u[1]};
        gap = sqrt(e[0] * e[0] + e[1] * e[1]);
    }
    *t = angle;
    return sqrt(gap * gap + (q[0] - p[0]) * (q[0] - p[0]));
}

/* The move of eye e's whole upper margin about c with pull direction at `angle` in the (u, f)
 * plane, onto the partners in g->partner; with t and need, each inner vertex's angle and pull. */
static lid_move lid_margin_move(const infer *g, int e, const double c[2], double angle, double *t,
                                double *need)
{
    const contour *up = &g->lid[e][0];
    double u[2] = {cos(angle), sin(angle)};
    lid_move m = {0.0, 0.0, 0.0};
    for (uint32_t i = 1; i + 1 < up->count; i++) {
        const double *p = at(g, up->v[i]), *q = &g->partner[3 * (size_t)i];
        double ti, ni;
        m.worst = fmax(m.worst, lid_vertex_move(c, u, p, q, &ti, &ni));
        m.pull = fmax(m.pull, ni);
        m.closure = fmax(m.closure, ti);
        if (t) {
            t[i] = ti;
            need[i] = ni;
        }
    }
    return m;
}

static double lid_move_cost(const lid_move *m) { return m->worst + FIT_PULL_COST * m->pull; }

/* Refits eye e's lid with its corrective (infer_groups.h): the centre the rotation was fitted
 * about or the starting one, and the pull direction, that leave the least gap (and, at nearly
 * equal gaps, need the least pull), by a search over directions refined by golden sections.
 * Replaces the rotation's pivot, closure and margin weights, and sets the corrective's needs
 * (g->fit_need); the pull's length and falloff follow from the group (lid_corrective_group).
 * Leaves the fit as it was when this closes the lid no better. */
static void refit_lid(infer *g, int e, fm__lid_fit *fit)
{
    const contour *up = &g->lid[e][0];
    uint32_t n = up->count;
    double centres[2][2], pivot[3];
    fm__frame_local(g->frame, fit->pivot, pivot);
    centres[0][0] = pivot[1];
    centres[0][1] = pivot[2];
    lid_start(g, e, centres[1]);
    for (uint32_t i = 1; i + 1 < n; i++)
        lid_partner(g, at(g, up->v[i]), &g->lid[e][1], &g->partner[3 * (size_t)i]);
    double best_cost = HUGE_VAL, best_angle = 0.0;
    int best_centre = 0;
    for (int k = 0; k < 2; k++) {
        for (int j = 0; j < FIT_DIRECTIONS; j++) {
            double angle = 2.0 * FM_PI * j / FIT_DIRECTIONS;
            lid_move m = lid_margin_move(g, e, centres[k], angle, NULL, NULL);
            if (m.closure > 1e-3 && lid_move_cost(&m) < best_cost) {
                best_cost = lid_move_cost(&m);
                best_angle = angle;
                best_centre = k;
            }
        }
    }
    if (best_cost == HUGE_VAL)
        return;
    /* Golden sections over the step either side of the best direction. */
    const double *c = centres[best_centre];
    double lo = best_angle - 2.0 * FM_PI / FIT_DIRECTIONS;
    double hi = best_angle + 2.0 * FM_PI / FIT_DIRECTIONS, r = 0.5 * (sqrt(5.0) - 1.0);
    for (int iter = 0; iter < 40; iter++) {
        double a = hi - r * (hi - lo), b = lo + r * (hi - lo);
        lid_move ma = lid_margin_move(g, e, c, a, NULL, NULL);
        lid_move mb = lid_margin_move(g, e, c, b, NULL, NULL);
        if (lid_move_cost(&ma) <= lid_move_cost(&mb))
            hi = b;
        else
            lo = a;
    }
    double angle = 0.5 * (lo + hi), *t = g->dist; /* dist: free scratch here */
    lid_move m = lid_margin_move(g, e, c, angle, t, g->fit_need[e]);
    if (lid_move_cost(&m) > best_cost) {
        angle = best_angle;
        m = lid_margin_move(g, e, c, angle, t, g->fit_need[e]);
    }
    double rest_gap = g->lid_rest_gap[e];
    if (!(m.closure > 1e-3) || !(m.worst < fit->closed_gap * rest_gap) || !(m.pull > 0.0))
        return;
    double *weight = g->lid_weight[e], *need = g->fit_need[e];
    weight[0] = weight[n - 1] = need[0] = need[n - 1] = 0.0;
    for (uint32_t i = 1; i + 1 < n; i++)
        weight[i] = clamp01(t[i] / m.closure);
    double axis_point[3] = {pivot[0], c[0], c[1]}, dir[3] = {0.0, cos(angle), sin(angle)};
    fm__frame_world(g->frame, axis_point, fit->pivot);
    fit->closure = m.closure;
    fm__frame_direction(g->frame, dir, fit->fit_pull); /* unit for now */
    fit->corrected_gap = m.worst / rest_gap;
    fit->corrected = 1;
}

/* The group eyelid_fit_<side> of a refitted lid and its muscle's origin, pull and radius: the
 * margin vertices' needs, the lid weights' rule (profile along l, fade above the margin) with
 * the needs for weights, over the falloff about the origin (on the rotation's axis) times the
 * largest need over the falloff, so that activation 1 moves each vertex by its need. */
static void lid_corrective_group(infer *g, int e, fm__lid_fit *fit)
{
    const contour *up = &g->lid[e][0];
    const double *need = g->fit_need[e];
    double *want = g->dist, o[3], reach = 0.0; /* dist: free scratch here */
    fm__frame_local(g->frame, fit->pivot, o);
    for (uint32_t v = 0; v < g->n; v++) {
        double gu = g->g_lid[e][0][v];
        want[v] = 0.0;
        if (g->w[G_SKIN][v] > 0.0f && gu < LID_FADE && gu < g->g_lid[e][1][v])
            want[v] = lid_profile(g, e, need, at(g, v)) * lid_fade(gu / LID_FADE);
    }
    for (uint32_t i = 0; i < up->count; i++)
        want[up->v[i]] = need[i];
    for (uint32_t v = 0; v < g->n; v++)
        if (want[v] > 0.0) {
            const double *p = at(g, v);
            double r[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
            reach = fmax(reach, sqrt(dot3(r, r)));
        }
    /* Twice the reach: the falloff stays above one half over the lid. */
    double radius = 2.0 * reach, pull = 0.0;
    float *w = g->w[G_EYELID_FIT_L + e];
    for (int pass = 0; pass < 2; pass++)
        for (uint32_t v = 0; v < g->n; v++) {
            if (!(want[v] > 0.0))
                continue;
            const double *p = at(g, v);
            double r[3] = {p[0] - o[0], p[1] - o[1], p[2] - o[2]};
            double f = falloff(sqrt(dot3(r, r)), radius);
            if (pass == 0)
                pull = fmax(pull, want[v] / f);
            else if (!g->have[G_EYELID_FIT_L + e])
                w[v] = (float)clamp01(want[v] / (f * pull));
        }
    double s = g->frame->scale;
    memcpy(fit->fit_origin, fit->pivot, sizeof fit->fit_origin);
    for (int k = 0; k < 3; k++)
        fit->fit_pull[k] *= pull * s;
    fit->fit_radius = radius * s;
}

/* ---- the mouth ----------------------------------------------------------------------------- */

typedef struct mouth {
    double centre_l, half_width; /* of the corners, along l */
    double corner[2][2];         /* (l, u) of the left and right corner */
    double mid[2];               /* (l, u) of the mouth centre */
    int closed;                  /* no slit: lips split by the mouth line */
} mouth;

/* The mouth line's height at l: through the right corner, the centre and the left corner,
 * level beyond the corners. */
static double mouth_line(const mouth *m, double l)
{
    const double *r = m->corner[1], *c = m->mid, *lc = m->corner[0];
    if (l <= r[0])
        return r[1];
    if (l >= lc[0])
        return lc[1];
    const double *a = l < c[0] ? r : c, *b = l < c[0] ? c : lc;
    return b[0] > a[0] ? a[1] + (l - a[0]) / (b[0] - a[0]) * (b[1] - a[1]) : a[1];
}

/* How much a skin vertex follows the jaw (builtin_face.c's jaw_weight in eye distances). below:
 * the vertex is on the lower lip's side of the slit. */
static double jaw_weight(const mouth *m, const double q[3], int below, double f_pivot,
                         double u_chin)
{
    double a = q[0] - m->centre_l, x = fabs(a), w;
    if (x <= m->half_width) {
        if (!below)
            return 0.0;
        double lip = 0.5 + 0.5 * cos(0.5 * FM_PI * x / m->half_width);
        w = lip + (1.0 - lip) * smooth01((mouth_line(m, q[0]) - q[1]) / JAW_RAMP);
    } else {
        double d = x - m->half_width, u_c = m->corner[a > 0.0 ? 0 : 1][1];
        w = smooth01(0.5 +
                     (u_c + JAW_LINE_SLOPE * d - q[1]) / (JAW_LINE_BAND + JAW_LINE_SLOPE * d));
    }
    /* Whole heads: nothing behind the jaw joint, fading down the neck. */
    w *= smooth01((q[2] - f_pivot) / JAW_BACK_FADE);
    w *= smooth01((q[1] - u_chin + NECK_TOP + NECK_FADE) / NECK_FADE);
    return w;
}

/* ---- the lip seal -------------------------------------------------------------------------- */

/* Whether the edge a-b is used by one polygon only (0 when there is no such edge). */
static int boundary_edge(const infer *g, uint32_t a, uint32_t b)
{
    for (uint32_t e = g->nb_first[a]; e < g->nb_first[a + 1]; e++)
        if (g->nb[e] == b)
            return g->nb_boundary[e];
    return 0;
}

/* The run of contour c around its mid along boundary edges, [*first, *last] (indices into
 * c->v): the lip's side of the mouth's opening. */
static void opening_run(const infer *g, const contour *c, uint32_t *first, uint32_t *last)
{
    uint32_t a = c->mid, b = c->mid;
    while (a > 0 && boundary_edge(g, c->v[a - 1], c->v[a]))
        a--;
    while (b + 1 < c->count && boundary_edge(g, c->v[b], c->v[b + 1]))
        b++;
    *first = a;
    *last = b;
}

/* Each lip's side of the slit into g->slit: its contour's run along the opening, from one end
 * of the opening to the other. The contours run on from there to the mouth corners, over
 * vertices that belong to both lips; where one lip's run stops short of the other's end, that
 * end is added to it, so that the two sides meet at the opening's ends. Without an opening
 * along both mids: the whole contours. */
static void find_slit(infer *g)
{
    uint32_t first[2], last[2];
    for (int k = 0; k < 2; k++)
        opening_run(g, &g->lip[k], &first[k], &last[k]);
    int open = first[0] < last[0] && first[1] < last[1];
    for (int k = 0; k < 2; k++) {
        const contour *c = &g->lip[k], *o = &g->lip[1 - k];
        uint32_t a = open ? first[k] : 0, b = open ? last[k] : c->count - 1, n = 0;
        /* along l, the end nearer the contour's own corner reaches further */
        double corner = at(g, c->v[0])[0];
        uint32_t end = o->v[first[1 - k]];
        if (open && fabs(at(g, end)[0] - corner) < fabs(at(g, c->v[a])[0] - corner))
            g->slit[k][n++] = end;
        for (uint32_t i = a; i <= b; i++)
            g->slit[k][n++] = c->v[i];
        corner = at(g, c->v[c->count - 1])[0];
        end = o->v[last[1 - k]];
        if (open && fabs(at(g, end)[0] - corner) < fabs(at(g, c->v[b])[0] - corner))
            g->slit[k][n++] = end;
        g->slit_count[k] = n;
    }
}

/* Where the path (count vertices) crosses p's l: segment *seg (path[*seg] to path[*seg + 1])
 * at fraction *frac, the crossing nearest p where there are several. 0 when it does not
 * reach p's l. */
static int same_l(const infer *g, const uint32_t *path, uint32_t count, const double p[3],
                  uint32_t *seg, double *frac)
{
    double best = HUGE_VAL;
    for (uint32_t j = 0; j + 1 < count; j++) {
        const double *a = at(g, path[j]), *b = at(g, path[j + 1]);
        double lo = fmin(a[0], b[0]), hi = fmax(a[0], b[0]);
        if (p[0] < lo || p[0] > hi)
            continue;
        double t = hi > lo ? (p[0] - a[0]) / (b[0] - a[0]) : 0.0, d = 0.0;
        for (int k = 1; k < 3; k++) { /* l is p's on the crossing */
            double c = a[k] + t * (b[k] - a[k]) - p[k];
            d += c * c;
        }
        if (d < best) {
            best = d;
            *seg = j;
            *frac = t;
        }
    }
    return best < HUGE_VAL;
}

/* The gap at vertex i of lip k's slit side: from the upper lip's point to the lower's, one of
 * them the vertex and the other its partner at the same l on the other side (0 without one). */
static void slit_gap(const infer *g, int k, uint32_t i, double d[3])
{
    const double *p = at(g, g->slit[k][i]);
    const uint32_t *other = g->slit[1 - k];
    uint32_t j;
    double t;
    d[0] = d[1] = d[2] = 0.0;
    if (!same_l(g, other, g->slit_count[1 - k], p, &j, &t))
        return;
    const double *a = at(g, other[j]), *b = at(g, other[j + 1]);
    for (int c = 0; c < 3; c++) {
        double q = a[c] + t * (b[c] - a[c]);
        d[c] = k == 0 ? q - p[c] : p[c] - q;
    }
}

/* The lip seal (infer_groups.h). Each lip vertex needs to move, along the mean gap, by the
 * share of the local gap that takes its slit side half way to the other's (interpolated along
 * l from the slit's vertices), times its lip's weight and a fade to 0 at LIP_DEPTH from its
 * contour. The muscles' pull is the largest need over the falloff, so that the weights, need /
 * (falloff |pull|), reach 1 and no further. */
static void infer_seal(infer *g, fm__lip_seal *seal)
{
    memset(seal, 0, sizeof *seal);
    find_slit(g);
    /* The pull's direction: the mean gap. What it leaves of a gap is the gap's part across
     * it; on MediaPipe's face the gaps turn by 10 degrees along the mouth, which leaves 9% of
     * the rest gap at the lip mids. */
    double dir[3] = {0.0, 0.0, 0.0}, widest = 0.0, d[3];
    for (int k = 0; k < 2; k++)
        for (uint32_t i = 0; i < g->slit_count[k]; i++) {
            slit_gap(g, k, i, d);
            widest = fmax(widest, sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]));
            for (int c = 0; c < 3; c++)
                dir[c] += d[c];
        }
    double len = sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
    if (!(widest > LIPS_APART) || !(len > 0.0))
        return;
    for (int c = 0; c < 3; c++)
        dir[c] /= len;
    for (int k = 0; k < 2; k++)
        for (uint32_t i = 0; i < g->slit_count[k]; i++) {
            slit_gap(g, k, i, d);
            g->slit_need[k][i] = 0.5 * fmax(0.0, d[0] * dir[0] + d[1] * dir[1] + d[2] * dir[2]);
        }
    /* The origin: the mouth centre, between the lip mids. */
    double up[3], low[3], o[3], reach = 0.0;
    fm__frame_local(g->frame, g->lm->at[FM__LM_LIP_UPPER_MID], up);
    fm__frame_local(g->frame, g->lm->at[FM__LM_LIP_LOWER_MID], low);
    for (int c = 0; c < 3; c++)
        o[c] = 0.5 * (up[c] + low[c]);
    for (int k = 0; k < 2; k++) {
        const float *lip = g->w[G_LIPS_UPPER + k];
        const double *need = g->slit_need[k];
        for (uint32_t v = 0; v < g->n; v++) {
            double depth = g->g_lip[k][v] / LIP_DEPTH, t, w = 0.0;
            uint32_t j;
            if (lip[v] > 0.0f && depth < 1.0 &&
                same_l(g, g->slit[k], g->slit_count[k], at(g, v), &j, &t))
                w = (need[j] + t * (need[j + 1] - need[j])) * lip[v] * (1.0 - smooth01(depth));
            g->seal_need[k][v] = w;
            const double *p = at(g, v);
            if (w > 0.0)
                reach = fmax(reach, sqrt((p[0] - o[0]) * (p[0] - o[0]) +
                                         (p[1] - o[1]) * (p[1] - o[1]) +
                                         (p[2] - o[2]) * (p[2] - o[2])));
        }
    }
    if (!(reach > 0.0))
        return;
    /* Twice the reach: the falloff stays above one half over the lips. */
    double radius = 2.0 * reach, pull = 0.0;
    for (int pass = 0; pass < 2; pass++)
        for (int k = 0; k < 2; k++)
            for (uint32_t v = 0; v < g->n; v++) {
                double need = g->seal_need[k][v];
                if (!(need > 0.0))
                    continue;
                const double *p = at(g, v);
                double f = falloff(sqrt((p[0] - o[0]) * (p[0] - o[0]) +
                                             (p[1] - o[1]) * (p[1] - o[1]) +
                                             (p[2] - o[2]) * (p[2] - o[2])),
                                        radius);
                if (pass == 0)
                    pull = fmax(pull, need / f);
                else if (!g->have[G_LIP_SEAL_UPPER + k])
                    g->w[G_LIP_SEAL_UPPER + k][v] = (float)clamp01(need / (f * pull));
            }
    double s = g->frame->scale, world[3];
    fm__frame_world(g->frame, o, seal->origin);
    fm__frame_direction(g->frame, dir, world);
    for (int c = 0; c < 3; c++) {
        seal->pull_upper[c] = pull * s * world[c];
        seal->pull_lower[c] = -seal->pull_upper[c];
    }
    seal->radius = radius * s;
    seal->rest_gap = widest;
    seal->valid = 1;
}

/* ---- putting it together ------------------------------------------------------------------- */

static const fm__landmark_id CORNERS[6] = {
    FM__LM_MOUTH_CORNER_L, FM__LM_MOUTH_CORNER_R, FM__LM_EYE_INNER_L,
    FM__LM_EYE_INNER_R,    FM__LM_EYE_OUTER_L,    FM__LM_EYE_OUTER_R,
};

/* The mesh's own weights of a group into w (dense). */
static void mesh_weights(const fm_mesh *mesh, const char *name, float *w, uint32_t n)
{
    uint32_t k;
    memset(w, 0, n * sizeof *w);
    if (fm_mesh_find_group(mesh, name, &k) != FM_OK)
        return;
    const fm__group *grp = &mesh->groups[k];
    for (uint32_t i = 0; i < grp->count; i++)
        w[grp->vertices[i]] = grp->weights[i];
}

/* skin and the eyeballs: the components holding the corners, and the other components lying
 * wholly near one eye's centre. */
static fm_result infer_parts(infer *g, fm_error *err, const char *fn)
{
    uint32_t skin = NONE;
    for (int i = 0; i < 6; i++) {
        uint32_t v = lm_vertex(g, CORNERS[i]);
        if (v == NONE)
            continue;
        if (skin == NONE)
            skin = g->component[v];
        else if (g->component[v] != skin)
            return fm__fail(err, FM_ERR_RANGE,
                            "%s: the landmarks are not on one connected surface (%s and %s)", fn,
                            fm__landmark_name(CORNERS[0]), fm__landmark_name(CORNERS[i]));
    }
    for (uint32_t v = 0; v < g->n; v++)
        if (!g->have[G_SKIN])
            g->w[G_SKIN][v] = skin != NONE && g->component[v] == skin ? 1.0f : 0.0f;
    /* Eyeballs: the largest distance of each component from either eye centre, in dist[]. */
    for (int e = 0; e < 2; e++) {
        int id = G_EYEBALL_L + e;
        if (g->have[id])
            continue;
        double centre[3], other[3];
        fm__frame_local(g->frame, g->lm->at[FM__LM_EYE_CENTRE_L + e], centre);
        fm__frame_local(g->frame, g->lm->at[FM__LM_EYE_CENTRE_L + 1 - e], other);
        for (uint32_t v = 0; v < g->n; v++)
            g->dist[v] = 0.0;
        for (uint32_t v = 0; v < g->n; v++) {
            const double *p = at(g, v);
            double d = 0.0, o = 0.0;
            for (int k = 0; k < 3; k++) {
                d += (p[k] - centre[k]) * (p[k] - centre[k]);
                o += (p[k] - other[k]) * (p[k] - other[k]);
            }
            /* a vertex nearer the other eye rules its component out */
            uint32_t c = g->component[v];
            g->dist[c] = fmax(g->dist[c], o < d ? HUGE_VAL : sqrt(d));
        }
        for (uint32_t v = 0; v < g->n; v++) {
            uint32_t c = g->component[v];
            int eyeball = c != skin && g->w[G_SKIN][v] <= 0.0f && g->dist[c] <= EYEBALL_REACH;
            g->w[id][v] = eyeball ? 1.0f : 0.0f;
        }
    }
    return FM_OK;
}

/* The lips and the jaw, from the mouth's two contours. Returns 0 when the mouth corners do not
 * span the mouth along l. */
static int infer_mouth(infer *g, int *closed)
{
    const fm__face_landmarks *lm = g->lm;
    uint32_t cl = lm_vertex(g, FM__LM_MOUTH_CORNER_L), cr = lm_vertex(g, FM__LM_MOUTH_CORNER_R);
    find_contour(g, cl, lm_vertex(g, FM__LM_LIP_UPPER_MID), cr, &g->lip[0]);
    block_inner(g, &g->lip[0], 1);
    find_contour(g, cl, lm_vertex(g, FM__LM_LIP_LOWER_MID), cr, &g->lip[1]);
    block_inner(g, &g->lip[0], 0);
    mouth m;
    double q[3], up[3], low[3];
    for (int k = 0; k < 2; k++) {
        fm__frame_local(g->frame, lm->at[FM__LM_MOUTH_CORNER_L + k], q);
        m.corner[k][0] = q[0];
        m.corner[k][1] = q[1];
    }
    fm__frame_local(g->frame, lm->at[FM__LM_LIP_UPPER_MID], up);
    fm__frame_local(g->frame, lm->at[FM__LM_LIP_LOWER_MID], low);
    m.mid[0] = 0.5 * (up[0] + low[0]);
    m.mid[1] = 0.5 * (up[1] + low[1]);
    m.centre_l = 0.5 * (m.corner[0][0] + m.corner[1][0]);
    m.half_width = 0.5 * (m.corner[0][0] - m.corner[1][0]);
    if (!(m.half_width > 1e-6))
        return 0;
    /* Without a slit between two lip mids (a mouth closed by geometry, or one lip mid), the
     * mouth line tells the lips apart instead of the surface. */
    m.closed = g->lip[0].count == 0 || g->lip[1].count == 0;
    *closed = m.closed;
    if (m.closed) {
        const contour *one = g->lip[0].count ? &g->lip[0] : &g->lip[1];
        distance_from(g, one, NULL, 1, g->g_lip[0]);
        memcpy(g->g_lip[1], g->g_lip[0], g->n * sizeof *g->g_lip[1]);
    } else {
        distance_from(g, &g->lip[0], &g->lip[1], 1, g->g_lip[0]);
        distance_from(g, &g->lip[1], &g->lip[0], 1, g->g_lip[1]);
    }
    double nose[3], chin[3];
    fm__frame_local(g->frame, lm->at[FM__LM_NOSE_TIP], nose);
    fm__frame_local(g->frame, lm->at[FM__LM_CHIN], chin);
    double f_pivot = nose[2] - JAW_PIVOT_BACK;
    for (uint32_t v = 0; v < g->n; v++) {
        if (!(g->w[G_SKIN][v] > 0.0f))
            continue;
        const double *p = at(g, v);
        /* Which side of the slit: the nearer contour. The corners are on both, so a vertex
         * whose nearest contour point is a corner (or a closed mouth) goes by the mouth line. */
        double gu = g->g_lip[0][v], gl = g->g_lip[1][v];
        int tie = gu == gl || (gu < HUGE_VAL && gl < HUGE_VAL && fabs(gu - gl) <= 1e-9 * (gu + gl));
        int upper = m.closed || tie ? p[1] >= mouth_line(&m, p[0]) : gu < gl;
        int corner = v == cl || v == cr;
        int in_mouth = fabs(p[0] - m.centre_l) <= m.half_width;
        if (!g->have[G_LIPS_UPPER] && (corner || (in_mouth && upper && gu <= LIP_DEPTH)))
            g->w[G_LIPS_UPPER][v] = 1.0f;
        if (!g->have[G_LIPS_LOWER] && (corner || (in_mouth && !upper && gl <= LIP_DEPTH)))
            g->w[G_LIPS_LOWER][v] = 1.0f;
        int below = corner || !upper;
        if (!g->have[G_JAW])
            g->w[G_JAW][v] = (float)clamp01(jaw_weight(&m, p, below, f_pivot, chin[1]));
    }
    if (!g->have[G_MAXILLA])
        for (uint32_t v = 0; v < g->n; v++)
            g->w[G_MAXILLA][v] = (float)clamp01(g->w[G_SKIN][v] * (1.0 - g->w[G_JAW][v]));
    return 1;
}

/* The lid margins of both eyes, their distance fields, the lid rotations and lid groups. */
static void infer_lids(infer *g, fm__group_list *out, int no_lid[2])
{
    for (int e = 0; e < 2; e++) {
        uint32_t inner = lm_vertex(g, (fm__landmark_id)(FM__LM_EYE_INNER_L + e));
        uint32_t outer = lm_vertex(g, (fm__landmark_id)(FM__LM_EYE_OUTER_L + e));
        contour *up = &g->lid[e][0], *low = &g->lid[e][1];
        find_contour(g, inner, lm_vertex(g, (fm__landmark_id)(FM__LM_EYELID_UPPER_MID_L + e)),
                     outer, up);
        block_inner(g, up, 1);
        find_contour(g, inner, lm_vertex(g, (fm__landmark_id)(FM__LM_EYELID_LOWER_MID_L + e)),
                     outer, low);
        block_inner(g, up, 0);
        distance_from(g, up, low, 0, g->g_lid[e][0]);
        distance_from(g, low, up, 0, g->g_lid[e][1]);
        no_lid[e] = 0;
        if (!g->have[G_EYELID_UPPER_L + e]) {
            no_lid[e] = !fit_lid(g, e, g->frame, &out->lid[e]);
            if (!no_lid[e] && out->lid[e].closed_gap > LID_FIT_GAP)
                refit_lid(g, e, &out->lid[e]);
            float *w = g->w[G_EYELID_UPPER_L + e];
            for (uint32_t v = 0; v < g->n && !no_lid[e]; v++) {
                double gu = g->g_lid[e][0][v];
                if (g->w[G_SKIN][v] > 0.0f && gu < LID_FADE && gu < g->g_lid[e][1][v])
                    w[v] = (float)clamp01(lid_profile(g, e, g->lid_weight[e], at(g, v)) *
                                         lid_fade(gu / LID_FADE));
            }
            /* the margin exactly as fitted */
            for (uint32_t i = 0; i < up->count && !no_lid[e]; i++)
                w[up->v[i]] = (float)g->lid_weight[e][i];
            if (!no_lid[e] && out->lid[e].corrected)
                lid_corrective_group(g, e, &out->lid[e]);
        }
        if (!g->have[G_EYELID_LOWER_L + e] && low->count >= 3) {
            double l0 = at(g, low->v[0])[0], l1 = at(g, low->v[low->count - 1])[0];
            double lo = fmin(l0, l1), hi = fmax(l0, l1);
            for (uint32_t v = 0; v < g->n; v++) {
                double gl = g->g_lid[e][1][v], l = at(g, v)[0];
                if (g->w[G_SKIN][v] > 0.0f && gl <= LOWER_LID_DEPTH && gl < g->g_lid[e][0][v] &&
                    l > lo && l < hi)
                    g->w[G_EYELID_LOWER_L + e][v] = 1.0f;
            }
        }
    }
}

/* skin_but_lid_margins: the skin, 0 on every margin vertex (corners included), rising to 1
 * away from it, faster below the eye than above. */
static void add_source(infer *g, uint32_t v, uint32_t *count)
{
    if (v == NONE || g->fill[v]) /* fill: free after build_edges, here "already a source" */
        return;
    g->fill[v] = 1;
    g->stack[(*count)++] = v;
}

static void infer_lid_free(infer *g)
{
    uint32_t count = 0;
    memset(g->fill, 0, g->n * sizeof *g->fill);
    for (int e = 0; e < 2; e++) {
        for (int k = 0; k < 2; k++) {
            const contour *c = &g->lid[e][k];
            for (uint32_t i = 0; i < c->count; i++)
                add_source(g, c->v[i], &count);
        }
        /* without margins, at least the eye's landmarks */
        static const fm__landmark_id IDS[4] = {FM__LM_EYE_INNER_L, FM__LM_EYE_OUTER_L,
                                               FM__LM_EYELID_UPPER_MID_L,
                                               FM__LM_EYELID_LOWER_MID_L};
        if (g->lid[e][0].count == 0 || g->lid[e][1].count == 0)
            for (int i = 0; i < 4; i++)
                add_source(g, lm_vertex(g, (fm__landmark_id)(IDS[i] + e)), &count);
    }
    geodesic(g, g->stack, count, 1.0, NONE, g->g_margins);
    for (uint32_t v = 0; v < g->n; v++) {
        double best = HUGE_VAL;
        int above = 1;
        for (int e = 0; e < 2; e++) {
            double gu = g->g_lid[e][0][v], gl = g->g_lid[e][1][v];
            if (fmin(gu, gl) < best) {
                best = fmin(gu, gl);
                above = gu <= gl;
            }
        }
        double gm = g->g_margins[v];
        double free =
            gm == HUGE_VAL ? 1.0 : smooth01(gm / (above ? MARGIN_FREE_UP : MARGIN_FREE_DOWN));
        g->w[G_LID_FREE][v] = (float)clamp01(g->w[G_SKIN][v] * free);
    }
}

/* How many vertices of the dense weights w are in the group. */
static uint32_t members(const float *w, uint32_t n)
{
    uint32_t count = 0;
    for (uint32_t v = 0; v < n; v++)
        count += w[v] > 0.0f;
    return count;
}

/* The emitted groups' descriptors, arrays and names, laid out in one block. */
static void plan_list(fm__layout *l, const infer *g, fm_vertex_group_desc **groups, uint32_t count,
                      uint32_t *sizes, uint32_t **vertices, float **weights, char **names)
{
    FM_LAYOUT_TAKE(l, *groups, count);
    uint32_t i = 0;
    for (int k = 0; k < G_COUNT; k++) {
        if (!g->emit[k])
            continue;
        FM_LAYOUT_TAKE(l, vertices[i], sizes[i]);
        FM_LAYOUT_TAKE(l, weights[i], sizes[i]);
        FM_LAYOUT_TAKE_PACKED(l, names[i], strlen(GROUP_NAMES[k]) + 1);
        i++;
    }
}

static fm_result publish(infer *g, const fm_allocator *a, fm__group_list *out, fm_error *err,
                         const char *fn)
{
    uint32_t sizes[G_COUNT], count = 0;
    for (int k = 0; k < G_COUNT; k++)
        if (g->emit[k])
            sizes[count++] = members(g->w[k], g->n);
    fm_vertex_group_desc *groups;
    uint32_t *vertices[G_COUNT];
    float *weights[G_COUNT];
    char *names[G_COUNT];
    fm__layout l = fm__layout_sizing();
    plan_list(&l, g, &groups, count, sizes, vertices, weights, names);
    void *block = l.overflow ? NULL : fm__alloc(a, l.size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory (%zu bytes)", fn, l.size);
    l = fm__layout_over(block);
    plan_list(&l, g, &groups, count, sizes, vertices, weights, names);
    uint32_t i = 0;
    for (int k = 0; k < G_COUNT; k++) {
        if (!g->emit[k])
            continue;
        uint32_t m = 0;
        for (uint32_t v = 0; v < g->n; v++)
            if (g->w[k][v] > 0.0f) {
                vertices[i][m] = v;
                weights[i][m++] = g->w[k][v];
            }
        memcpy(names[i], GROUP_NAMES[k], strlen(GROUP_NAMES[k]) + 1);
        groups[i].name = names[i];
        groups[i].vertices = vertices[i];
        groups[i].weights = weights[i];
        groups[i].count = m;
        i++;
    }
    out->groups = groups;
    out->count = count;
    out->block = block;
    out->block_size = l.size;
    return FM_OK;
}

fm_result fm__infer_groups(const fm_mesh *mesh, const fm__face_frame *frame,
                           const fm__face_landmarks *landmarks, const fm_allocator *a,
                           fm__group_list *out, fm__report *report, fm_error *err, const char *fn)
{
    memset(out, 0, sizeof *out);
    infer g;
    memset(&g, 0, sizeof g);
    g.mesh = mesh;
    g.frame = frame;
    g.lm = landmarks;
    g.n = mesh->vertex_count;
    size_t neighbours = 2 * (size_t)mesh->index_count;
    fm__layout l = fm__layout_sizing();
    plan_scratch(&l, &g, g.n, neighbours);
    size_t scratch_size = l.size;
    void *scratch = l.overflow ? NULL : fm__alloc(a, scratch_size);
    if (!scratch)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory (%zu bytes)", fn,
                        scratch_size);
    l = fm__layout_over(scratch);
    plan_scratch(&l, &g, g.n, neighbours);
    memset(g.blocked, 0, g.n);

    for (uint32_t v = 0; v < g.n; v++) {
        double p[3] = {mesh->x[v], mesh->y[v], mesh->z[v]};
        fm__frame_local(frame, p, &g.q[3 * (size_t)v]);
    }
    for (int k = 0; k < G_COUNT; k++) {
        uint32_t index;
        g.have[k] = fm_mesh_find_group(mesh, GROUP_NAMES[k], &index) == FM_OK;
        mesh_weights(mesh, GROUP_NAMES[k], g.w[k], g.n); /* zeros when the mesh lacks it */
    }
    build_edges(&g);
    build_components(&g);
    int closed = 0, no_lid[2] = {0, 0};
    fm_result r = infer_parts(&g, err, fn);
    if (r == FM_OK && members(g.w[G_SKIN], g.n) == 0)
        r = fm__fail(err, FM_ERR_RANGE, "%s: no vertex is skin (the mesh's skin group is empty)",
                     fn);
    if (r == FM_OK && !infer_mouth(&g, &closed))
        r = fm__fail(err, FM_ERR_RANGE, "%s: the mouth corners do not span the mouth (mirrored?)",
                     fn);
    if (r == FM_OK) {
        infer_lids(&g, out, no_lid);
        if (!closed)
            infer_seal(&g, &out->seal);
        if (!g.have[G_LID_FREE])
            infer_lid_free(&g);
        for (int k = 0; k < 4; k++) {
            const float *base = g.w[MASKS[k]];
            for (int side = 0; side < 2; side++) {
                int id = G_SIDED + 2 * k + side;
                if (g.have[id])
                    continue;
                for (uint32_t v = 0; v < g.n; v++) {
                    double sigma = smooth01(0.5 + g.q[3 * (size_t)v] / SIDE_WIDTH);
                    g.w[id][v] = (float)clamp01(base[v] * (side ? 1.0 - sigma : sigma));
                }
            }
        }
        /* A mesh with lower teeth or a tongue of its own: they turn with the jaw. */
        int inside = g.have[G_TEETH_LOWER] || g.have[G_TONGUE];
        if (!g.have[G_JAW_BONE] && inside)
            for (uint32_t v = 0; v < g.n; v++)
                g.w[G_JAW_BONE][v] =
                    fmaxf(g.w[G_JAW][v], fmaxf(g.w[G_TEETH_LOWER][v], g.w[G_TONGUE][v]));
        for (int k = 0; k < G_COUNT; k++) {
            int optional = k == G_EYEBALL_L || k == G_EYEBALL_R || k == G_EYELID_LOWER_L ||
                           k == G_EYELID_LOWER_R;
            if (k == G_EYELID_UPPER_L || k == G_EYELID_UPPER_R)
                optional = 1, g.emit[k] = !g.have[k] && out->lid[k - G_EYELID_UPPER_L].valid;
            else if (k == G_LIP_SEAL_UPPER || k == G_LIP_SEAL_LOWER)
                optional = 1, g.emit[k] = !g.have[k] && out->seal.valid;
            else if (k == G_EYELID_FIT_L || k == G_EYELID_FIT_R)
                optional = 1, g.emit[k] = !g.have[k] && out->lid[k - G_EYELID_FIT_L].corrected;
            else if (k == G_JAW_BONE)
                optional = 1, g.emit[k] = !g.have[k] && inside;
            else if (k == G_TEETH_LOWER || k == G_TONGUE)
                g.emit[k] = 0;
            else
                g.emit[k] = !g.have[k];
            if (optional && members(g.w[k], g.n) == 0)
                g.emit[k] = 0;
        }
        r = publish(&g, a, out, err, fn);
    }
    if (r != FM_OK) {
        fm__free(a, scratch, scratch_size);
        memset(out, 0, sizeof *out);
        return r;
    }
    if (report) {
        for (uint32_t i = 0; i < out->count; i++) {
            fm__report_line(report, "inferred group %s: %u vertices", out->groups[i].name,
                            (unsigned)out->groups[i].count);
            if (out->groups[i].count == 0)
                fm__report_line(report, "warning: the inferred group %s is empty",
                                out->groups[i].name);
        }
        if (closed)
            fm__report_line(report, "warning: the mouth has no slit between its lip mids "
                                    "(fm_mesh_prepare opens it): the lips are split by the "
                                    "mouth line and cannot part");
        if (out->seal.valid)
            fm__report_line(report,
                            "lips apart at rest (widest gap %.3f eye distances): the muscles "
                            "lip_seal_upper and lip_seal_lower close them (AU24, AU23)",
                            out->seal.rest_gap);
        for (int e = 0; e < 2; e++) {
            const char *side = e ? "right" : "left";
            if (no_lid[e])
                fm__report_line(report,
                                "warning: the %s eye has no lid geometry (no upper and lower "
                                "margin apart from eye_inner to eye_outer): its lid will not "
                                "close",
                                side);
            if (no_lid[e] || !out->lid[e].valid)
                continue;
            const fm__lid_fit *fit = &out->lid[e];
            if (fit->corrected)
                fm__report_line(report,
                                "one rotation closes the %s upper lid only to %.1f%% of its "
                                "rest gap: turned with the corrective muscle eyelid_fit%s "
                                "(AU7, AU43, AU45, AU46) it closes to %.1f%%",
                                side, 100.0 * fit->closed_gap, e ? "_r" : "_l",
                                100.0 * fit->corrected_gap);
            double left = fit->corrected ? fit->corrected_gap : fit->closed_gap;
            const char *what = fit->corrected ? "one rotation with its corrective" : "one rotation";
            if (left >= LID_GAP_WARN)
                fm__report_line(report,
                                "warning: %s closes the %s upper lid only to %.0f%% of its "
                                "rest gap",
                                what, side, 100.0 * left);
        }
    }
    fm__free(a, scratch, scratch_size);
    fm__ok(err);
    return FM_OK;
}

void fm__group_list_free(const fm_allocator *a, fm__group_list *list)
{
    if (!list)
        return;
    fm__free(a, list->block, list->block_size);
    memset(list, 0, sizeof *list);
}
