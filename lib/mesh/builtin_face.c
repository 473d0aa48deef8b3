/* The built-in face: a procedural human face generated from a few proportions, so that the
 * library can animate something with no data files at all.
 *
 * Construction. The skin is a grid of quads, rows from the chin up and columns from the right
 * ear to the left one. Each column has a parameter u in [-1, 1] and each row a height y; a vertex
 * sits at x = u * W(y), where W is the face's half width at that height, and its depth is a
 * smooth height field (a rounded head plus nose, brows, cheeks, lips and chin). Knot rows and
 * columns are placed exactly on the eye line, the mouth line, the eye corners and the mouth
 * corners, so that the openings are grid lines:
 * - the mouth is a slit along its row: between the corners every vertex exists twice, once for
 *   the upper lip (used by the quads above) and once for the lower lip (the quads below). At rest
 *   the two copies coincide; the jaw and lip muscles move them apart.
 * - each eye is a slit too, opened into an almond: near the eye the skin lies on a lid surface,
 *   an ellipsoid of revolution about the x axis through the eye's centre. The upper margin sits at
 *   latitude alpha(x) on it and the lower at -beta(x). A rotation about that axis keeps the
 *   surface on itself, so turning the upper margin by alpha(x) + beta(x) lays it exactly on the
 *   lower one: the lid weights are (alpha(x) + beta(x)) / (alpha0 + beta0), so one rotation by
 *   alpha0 + beta0 closes the whole lid.
 * Every value is computed from |x| and given the side's sign at the end, so the face is an exact
 * mirror image of itself. */
#include <math.h>
#include <string.h>

#include "alloc.h"
#include "block.h"
#include "constants.h"
#include "error.h"
#include "facemuscle/facemuscle.h"

/* ---- proportions (metres) ---------------------------------------------------------------- */

/* Heights of the knot rows, bottom up. */
#define Y_CHIN_BOTTOM (-0.122)
#define Y_MOUTH (-0.072)
#define Y_NOSE_BASE (-0.049)
#define Y_EYE 0.0
#define Y_BROW 0.024
#define Y_TOP 0.088

/* The nose's ridge runs from the bridge down to the tip. */
#define Y_NOSE_BRIDGE 0.006
#define Y_NOSE_TIP (-0.041)

/* Eyes: centre, half width of the opening, lid surface (semi-axis a along x, radius b about
 * it), the margins' latitudes at the middle of the eye, and how far the eyeball sits inside. */
#define EYE_X 0.032
#define EYE_HALF_WIDTH 0.015
#define LID_A 0.0245
#define LID_B 0.0125
#define LID_ALPHA0 0.52 /* radians above the eye line: the upper margin */
#define LID_BETA0 0.34  /* below: the lower margin */
#define LID_TOP 0.85    /* latitude where the upper lid meets the brow */
#define LID_BOTTOM (-0.95)
#define EYEBALL_SCALE 0.955

#define MOUTH_HALF_WIDTH 0.025

/* Texture coordinates: the skin grid fills [0, SKIN_UV_WIDTH] x [0, 1], the eyes are discs to
 * its right. */
#define SKIN_UV_WIDTH 0.8
#define EYE_UV_U 0.9
#define EYE_UV_V_LEFT 0.85
#define EYE_UV_V_RIGHT 0.6
#define EYE_UV_RADIUS 0.09
#define CHIN_ROUND 0.016  /* how far the outline rises at the sides of the chin */
#define CROWN_ROUND 0.018 /* and falls at the sides of the forehead */

/* Detail levels: intervals of the grid between knots. Rows: chin-mouth, mouth-nose base,
 * nose base-eye, eye-brow, brow-top. Columns (each half): centre-eye inner corner, eye inner
 * corner-mouth corner, mouth corner-eye outer corner, eye outer corner-ear. Lid rows: how many
 * rows above and below the eye line lie fully on the lid surface. */
typedef struct detail {
    int rows[5];
    int cols[4];
    int lid_up, lid_down;
    int eyeball_segments;
} detail;

#define DETAIL_LEVELS 3
#define DEFAULT_DETAIL 2 /* what detail 0 gives */

static const detail DETAILS[DETAIL_LEVELS] = {
    {{5, 3, 6, 4, 6}, {3, 1, 3, 3}, 2, 1, 12},
    {{7, 4, 8, 5, 8}, {4, 2, 4, 4}, 2, 1, 16},
    {{9, 5, 9, 6, 9}, {5, 2, 5, 5}, 3, 1, 20},
};

/* ---- small math -------------------------------------------------------------------------- */

static double smooth01(double t)
{
    t = t < 0.0 ? 0.0 : (t > 1.0 ? 1.0 : t);
    return t * t * (3.0 - 2.0 * t);
}

static double bump(double x, double y, double cx, double cy, double sx, double sy)
{
    double dx = (x - cx) / sx, dy = (y - cy) / sy;
    return exp(-0.5 * (dx * dx + dy * dy));
}

/* Catmull-Rom through the knots (t ascending), clamped at the ends. */
static double spline(const double (*k)[2], int n, double t)
{
    if (t <= k[0][0])
        return k[0][1];
    if (t >= k[n - 1][0])
        return k[n - 1][1];
    int i = 0;
    while (t > k[i + 1][0])
        i++;
    double p0 = k[i > 0 ? i - 1 : i][1], p1 = k[i][1], p2 = k[i + 1][1];
    double p3 = k[i + 2 < n ? i + 2 : i + 1][1];
    double s = (t - k[i][0]) / (k[i + 1][0] - k[i][0]);
    return 0.5 * (2.0 * p1 + (p2 - p0) * s + (2.0 * p0 - 5.0 * p1 + 4.0 * p2 - p3) * s * s +
                  (3.0 * p1 - p0 - 3.0 * p2 + p3) * s * s * s);
}

/* Half width of the face at height y: chin, jaw, cheeks, temples, forehead. */
static double half_width(double y)
{
    static const double knots[][2] = {
        {Y_CHIN_BOTTOM, 0.026}, {-0.110, 0.038}, {-0.092, 0.050}, {-0.065, 0.062}, {-0.035, 0.070},
        {-0.010, 0.072},        {0.035, 0.071},  {0.065, 0.064},  {Y_TOP, 0.050},
    };
    return spline(knots, (int)(sizeof knots / sizeof knots[0]), y);
}

/* Depth of the skin at (|x|, y), u = |x| / W(y): a rounded head with the features on it. */
static double skin_depth(double x, double y, double u)
{
    double z = 0.088 * (sqrt(1.0 - 0.85 * u * u) - 1.0); /* the head turning away at the sides */
    if (y > 0.03)
        z -= 7.0 * (y - 0.03) * (y - 0.03); /* forehead sloping back */
    if (y < -0.095)
        z -= 6.0 * (y + 0.095) * (y + 0.095); /* chin turning under */
    /* Nose: a ridge from the bridge to the tip (ridge_t from 0 to 1), then the wings and the
     * drop to the lip. */
    double ridge_t = smooth01((Y_NOSE_BRIDGE - y) / (Y_NOSE_BRIDGE - Y_NOSE_TIP));
    double ridge_h = 0.005 + 0.024 * ridge_t * ridge_t;
    double ridge_w = 0.0050 + 0.0045 * ridge_t;
    double below_tip = smooth01((-0.039 + 40.0 * x * x - y) / 0.009); /* rounder at the wings */
    double nose = ridge_h * exp(-0.5 * (x / ridge_w) * (x / ridge_w)) * (1.0 - below_tip);
    if (y > Y_NOSE_BRIDGE) /* above the bridge the ridge fades into the brow */
        nose *= exp(-0.5 * ((y - Y_NOSE_BRIDGE) / 0.008) * ((y - Y_NOSE_BRIDGE) / 0.008));
    z += nose;
    z += 0.0080 * bump(x, y, 0.0120, -0.042, 0.0045, 0.0045); /* nostril wings */
    z -= 0.0080 * bump(x, y, EYE_X, 0.001, 0.015, 0.011);     /* eye sockets */
    z += 0.0050 * bump(x, y, 0.030, 0.021, 0.022, 0.0065);    /* brow ridge */
    z += 0.0070 * bump(x, y, 0.045, -0.030, 0.015, 0.014);    /* cheekbones */
    z += 0.0150 * bump(x, y, 0.0, -0.074, 0.028, 0.022);      /* muzzle over the teeth */
    z += 0.0055 * bump(x, y, 0.0, -0.0670, 0.016, 0.0040);    /* upper lip */
    z += 0.0060 * bump(x, y, 0.0, -0.0785, 0.015, 0.0042);    /* lower lip */
    z -= 0.0040 * bump(x, y, 0.0, -0.0895, 0.018, 0.0045);    /* groove under the lower lip */
    z += 0.0090 * bump(x, y, 0.0, -0.1040, 0.015, 0.0090);    /* chin */
    z -= 0.0020 * bump(0.0, y, 0.0, Y_MOUTH, 1.0, 0.0016) * (1.0 - smooth01((x - 0.016) / 0.010));
    /* ^ the line where the lips meet */
    return z;
}

/* ---- the grid ---------------------------------------------------------------------------- */

typedef struct face_grid {
    int rows, cols, centre;           /* centre: the column at x = 0 */
    int row_mouth, row_eye;           /* knot rows */
    int col_mouth;                    /* offset of the mouth corners from the centre column */
    int col_eye_inner, col_eye_outer; /* offsets of the eye corners */
    double row_y[64];
    double col_u[64]; /* u of the column offsets 0 .. half */
    double lid_cz;    /* depth of the eyes' centres */
} face_grid;

/* Fills values[0 .. sum(counts)] by linear steps between the knots. */
static void knot_steps(const double *knots, const int *counts, int segments, double *values)
{
    int at = 0;
    for (int s = 0; s < segments; s++)
        for (int i = 0; i < counts[s]; i++)
            values[at++] = knots[s] + (knots[s + 1] - knots[s]) * i / counts[s];
    values[at] = knots[segments];
}

static void grid_init(face_grid *g, const detail *d)
{
    const double ys[6] = {Y_CHIN_BOTTOM, Y_MOUTH, Y_NOSE_BASE, Y_EYE, Y_BROW, Y_TOP};
    knot_steps(ys, d->rows, 5, g->row_y);
    g->rows = d->rows[0] + d->rows[1] + d->rows[2] + d->rows[3] + d->rows[4] + 1;
    g->row_mouth = d->rows[0];
    g->row_eye = d->rows[0] + d->rows[1] + d->rows[2];
    const double w_eye = half_width(Y_EYE), w_mouth = half_width(Y_MOUTH);
    const double us[5] = {0.0, (EYE_X - EYE_HALF_WIDTH) / w_eye, MOUTH_HALF_WIDTH / w_mouth,
                          (EYE_X + EYE_HALF_WIDTH) / w_eye, 1.0};
    knot_steps(us, d->cols, 4, g->col_u);
    int half = d->cols[0] + d->cols[1] + d->cols[2] + d->cols[3];
    g->cols = 2 * half + 1;
    g->centre = half;
    g->col_eye_inner = d->cols[0];
    g->col_mouth = d->cols[0] + d->cols[1];
    g->col_eye_outer = d->cols[0] + d->cols[1] + d->cols[2];
    /* The eye's centre lies as deep as makes its corners touch the skin (their mean depth). */
    double inner = skin_depth(EYE_X - EYE_HALF_WIDTH, Y_EYE, us[1]);
    double outer = skin_depth(EYE_X + EYE_HALF_WIDTH, Y_EYE, us[3]);
    double rho = LID_B * sqrt(1.0 - (EYE_HALF_WIDTH / LID_A) * (EYE_HALF_WIDTH / LID_A));
    g->lid_cz = 0.5 * (inner + outer) - rho;
}

/* Opening profile along the eye: 1 in the middle, 0 at the corners. */
static double eye_profile(double dx)
{
    double t = dx / EYE_HALF_WIDTH;
    return t >= 1.0 ? 0.0 : sqrt(1.0 - t * t);
}

/* The point of the lid surface at |x| and latitude lat (radians about the eye's axis). */
static void lid_point(const face_grid *g, double x, double lat, double scale, double p[3])
{
    double dx = (x - EYE_X) / (LID_A * scale);
    double rho = dx < 1.0 && dx > -1.0 ? LID_B * scale * sqrt(1.0 - dx * dx) : 0.0;
    p[0] = x;
    p[1] = Y_EYE + rho * sin(lat);
    p[2] = g->lid_cz + rho * cos(lat);
}

/* Where on the lid a vertex of row offset k from the eye line lies, and how much (0 .. 1) the
 * lid surface rather than the skin field decides its position. lower: the lower margin copy. */
static double lid_latitude(const detail *d, double dx, int k, int lower)
{
    double p = eye_profile(dx);
    if (k == 0)
        return lower ? -LID_BETA0 * p : LID_ALPHA0 * p;
    if (k > 0) {
        double t = (double)k / d->lid_up, a = LID_ALPHA0 * p;
        return fmin(a + t * (LID_TOP - a), 1.5);
    }
    double t = (double)-k / d->lid_down, b = -LID_BETA0 * p;
    return fmax(b + t * (LID_BOTTOM - b), -1.5);
}

/* 1 across the eye's opening, fading to 0 where the lid surface ends. */
static double lid_across(double dx)
{
    return 1.0 - smooth01((dx - EYE_HALF_WIDTH) / (LID_A - EYE_HALF_WIDTH));
}

static double lid_share(const detail *d, double dx, int k)
{
    double across = lid_across(dx);
    double along; /* the brow row (k = rows[3]) and above keep the skin's own shape */
    if (k >= 0)
        along = k <= d->lid_up ? 1.0
                               : 1.0 - smooth01((double)(k - d->lid_up) / (d->rows[3] - d->lid_up));
    else
        along = -k <= d->lid_down ? 1.0 : 1.0 - smooth01((-k - d->lid_down) / 2.0);
    return across * along;
}

/* Position of grid vertex (row, column offset from the centre >= 0), for |x|. */
static void skin_point(const face_grid *g, const detail *d, int row, int off, int lower,
                       double p[3])
{
    double y = g->row_y[row], u = g->col_u[off];
    double x = u * half_width(y);
    /* Round the outline: below the mouth and above the brows the rows bend toward the middle,
     * so the chin and the crown are curves rather than straight cuts. */
    if (y < Y_MOUTH) {
        double t = (Y_MOUTH - y) / (Y_MOUTH - Y_CHIN_BOTTOM);
        y += CHIN_ROUND * u * u * t * t;
    }
    if (y > Y_BROW) {
        double t = (y - Y_BROW) / (Y_TOP - Y_BROW);
        y -= CROWN_ROUND * u * u * t * t;
    }
    p[0] = x;
    p[1] = y;
    p[2] = skin_depth(x, y, u);
    double dx = fabs(x - EYE_X);
    int k = row - g->row_eye;
    double share = dx < LID_A ? lid_share(d, dx, k) : 0.0;
    if (share > 0.0) {
        double q[3];
        lid_point(g, x, lid_latitude(d, dx, k, lower), 1.0, q);
        for (int i = 1; i < 3; i++)
            p[i] += share * (q[i] - p[i]);
    }
}

/* ---- assembly ---------------------------------------------------------------------------- */

enum {
    G_SKIN,
    G_LIPS_UPPER,
    G_LIPS_LOWER,
    G_JAW,
    G_MAXILLA,
    G_CHIN,
    G_NOSE,
    G_FOREHEAD,
    G_EYELID_UPPER, /* _l, then _r at +1: every sided group is a pair */
    G_EYELID_UPPER_R,
    G_EYELID_LOWER,
    G_EYELID_LOWER_R,
    G_BROW,
    G_BROW_R,
    G_CHEEK,
    G_CHEEK_R,
    G_EYEBALL,
    G_EYEBALL_R,
    G_LID_FREE,
    G_COUNT
};

static const char *const GROUP_NAMES[G_COUNT] = {
    "skin",
    "lips_upper",
    "lips_lower",
    "jaw",
    "maxilla",
    "chin",
    "nose",
    "forehead",
    "eyelid_upper_l",
    "eyelid_upper_r",
    "eyelid_lower_l",
    "eyelid_lower_r",
    "brow_l",
    "brow_r",
    "cheek_l",
    "cheek_r",
    "eyeball_l",
    "eyeball_r",
    "skin_but_lid_margins",
};

enum {
    L_MOUTH_CORNER, /* _l, then _r at +1 */
    L_MOUTH_CORNER_R,
    L_EYE_INNER,
    L_EYE_INNER_R,
    L_EYE_OUTER,
    L_EYE_OUTER_R,
    L_EYE_CENTRE,
    L_EYE_CENTRE_R,
    L_EYELID_UPPER_MID,
    L_EYELID_UPPER_MID_R,
    L_EYELID_LOWER_MID,
    L_EYELID_LOWER_MID_R,
    L_BROW_INNER,
    L_BROW_INNER_R,
    L_BROW_OUTER,
    L_BROW_OUTER_R,
    L_LIP_UPPER_MID,
    L_LIP_LOWER_MID,
    L_NOSE_TIP,
    L_NOSE_BRIDGE,
    L_CHIN,
    L_FOREHEAD,
    L_COUNT
};

static const char *const LANDMARK_NAMES[L_COUNT] = {
    "mouth_corner_l",     "mouth_corner_r",     "eye_inner_l",
    "eye_inner_r",        "eye_outer_l",        "eye_outer_r",
    "eye_centre_l",       "eye_centre_r",       "eyelid_upper_mid_l",
    "eyelid_upper_mid_r", "eyelid_lower_mid_l", "eyelid_lower_mid_r",
    "brow_inner_l",       "brow_inner_r",       "brow_outer_l",
    "brow_outer_r",       "lip_upper_mid",      "lip_lower_mid",
    "nose_tip",           "nose_bridge",        "chin",
    "forehead",
};

/* The generator's working arrays, one allocation (plan_builder). */
typedef struct builder {
    uint32_t vertex_count;
    float *xyz;
    float *uv;               /* per vertex; every corner of a vertex shares it */
    float *corner_uvs;       /* per corner, for the mesh */
    uint32_t *upper, *lower; /* per grid point: its vertex, or a split one's upper/lower copy */
    uint32_t polygon_count, index_count;
    uint32_t *sizes, *indices;
    uint32_t *members[G_COUNT];
    float *weights[G_COUNT];
    uint32_t member_count[G_COUNT];
    uint32_t landmark[L_COUNT];
} builder;

static uint32_t add_vertex(builder *b, double x, double y, double z, double u, double v_)
{
    uint32_t v = b->vertex_count++;
    b->uv[2 * v + 0] = (float)u;
    b->uv[2 * v + 1] = (float)v_;
    b->xyz[3 * v + 0] = (float)x;
    b->xyz[3 * v + 1] = (float)y;
    b->xyz[3 * v + 2] = (float)z;
    return v;
}

static void add_member(builder *b, int group, uint32_t v, double weight)
{
    if (weight <= 0.0)
        return;
    uint32_t k = b->member_count[group]++;
    b->members[group][k] = v;
    b->weights[group][k] = (float)(weight > 1.0 ? 1.0 : weight);
}

/* Adds a polygon, its corners counter-clockwise seen from the front, or clockwise when flip
 * (the mirror image of a polygon built for the left side). */
static void add_polygon(builder *b, uint32_t n, const uint32_t *corners, int flip)
{
    b->sizes[b->polygon_count++] = n;
    for (uint32_t i = 0; i < n; i++)
        b->indices[b->index_count++] = corners[flip ? (n - i) % n : i];
}

/* How much a skin vertex at (|x|, y) follows the jaw: the mandible below the mouth line and,
 * beside the mouth, below a line from the mouth corner up toward the ear, with a margin that
 * widens away from the corner so the cheek stretches rather than tears. The lower lip follows
 * fully in the middle and by half at the corners. */
static double lower_lip_jaw_weight(double x)
{
    double t = x / MOUTH_HALF_WIDTH;
    return 0.5 + 0.5 * (t < 1.0 ? cos(0.5 * FM_PI * t) : 0.0);
}

static double jaw_weight(double x, double y)
{
    if (x <= MOUTH_HALF_WIDTH) {
        /* Less toward the corners, so the open mouth is an oval; fully 1 lower down. */
        if (y >= Y_MOUTH)
            return 0.0;
        double lip = lower_lip_jaw_weight(x);
        return lip + (1.0 - lip) * smooth01((Y_MOUTH - y) / 0.012);
    }
    double sx = x - MOUTH_HALF_WIDTH;
    double line_y = Y_MOUTH + 0.45 * sx;
    double band = 0.005 + 0.45 * sx;
    return smooth01(0.5 + (line_y - y) / band);
}

/* How much the brow and eye-ring muscles may move a vertex: 0 on both lid margins, the eye
 * corners included, rising to 1 a few rows away. The lids belong to their rotations (and the
 * corners to their ligaments), which keeps a closed lid exactly closed whatever the brows do. */
static double lid_margin_freedom(const detail *d, double dx, int k)
{
    double t = k >= 0 ? k / (d->lid_up + 1.0) : -k / (d->lid_down + 1.0);
    return 1.0 - lid_across(dx) * (1.0 - smooth01(t));
}

/* Lid rotation weight of an upper-lid vertex k rows above the eye line: exact on the margin,
 * fading toward the brow so the lid folds under it. */
static double lid_weight(const detail *d, double dx, int k)
{
    if (k < 0 || k > d->lid_up + 1)
        return 0.0;
    return eye_profile(dx) * (1.0 - k / (d->lid_up + 1.5));
}

/* Adds the eyeball cap of one eye: a pupil vertex, two round rings (pupil and iris edge) and two
 * rings out to the rim, on the lid surface shrunk to EYEBALL_SCALE. Returns the pupil vertex. */
static uint32_t add_eyeball(builder *b, const face_grid *g, double sign, int segments, int group)
{
    const double ae = LID_A * EYEBALL_SCALE, be = LID_B * EYEBALL_SCALE;
    const double round_r[2] = {0.0020, 0.0060}, rim_angle[2] = {0.95, 1.30};
    /* Texture space: each eye a disc beside the skin's rectangle, rings evenly spaced. */
    const double uv_u = EYE_UV_U, uv_v = sign > 0.0 ? EYE_UV_V_LEFT : EYE_UV_V_RIGHT;
    uint32_t centre = add_vertex(b, sign * EYE_X, Y_EYE, g->lid_cz + be, uv_u, uv_v);
    add_member(b, group, centre, 1.0);
    uint32_t first = b->vertex_count;
    for (int ring = 0; ring < 4; ring++) {
        for (int s = 0; s < segments; s++) {
            double phi = 2.0 * FM_PI * s / segments;
            double ex, ey, ez;
            if (ring < 2) {
                ex = round_r[ring] * cos(phi);
                ey = round_r[ring] * sin(phi);
                ez = sqrt(be * be * (1.0 - (ex / ae) * (ex / ae)) - ey * ey);
            } else {
                double th = rim_angle[ring - 2];
                ex = ae * sin(th) * cos(phi);
                ey = be * sin(th) * sin(phi);
                ez = be * cos(th);
            }
            double r = EYE_UV_RADIUS * (ring + 1) / 4.0;
            uint32_t v = add_vertex(b, sign * (EYE_X + ex), Y_EYE + ey, g->lid_cz + ez,
                                    uv_u + sign * r * cos(phi), uv_v + r * sin(phi));
            add_member(b, group, v, 1.0);
        }
    }
    int flip = sign < 0.0;
    for (int s = 0; s < segments; s++) {
        uint32_t a = first + (uint32_t)s, c = first + (uint32_t)((s + 1) % segments);
        const uint32_t fan[3] = {centre, a, c};
        add_polygon(b, 3, fan, flip);
        for (uint32_t ring = 0; ring < 3; ring++) {
            uint32_t in0 = a + ring * (uint32_t)segments, in1 = c + ring * (uint32_t)segments;
            const uint32_t quad[4] = {in0, in0 + (uint32_t)segments, in1 + (uint32_t)segments, in1};
            add_polygon(b, 4, quad, flip);
        }
    }
    return centre;
}

/* Which grid vertices exist twice: the interior of the mouth row and of each eye's row. */
static int is_split(const face_grid *g, int row, int off)
{
    if (row == g->row_mouth)
        return off < g->col_mouth;
    if (row == g->row_eye)
        return off > g->col_eye_inner && off < g->col_eye_outer;
    return 0;
}

/* The eyebrow: an arch over the eye, thickest a little inside its middle, thinning outward. */
static int in_brow(double x, double y)
{
    if (x < 0.010 || x > 0.058)
        return 0;
    double t = (x - 0.030) / 0.028;
    double arch = Y_BROW + 0.003 - 0.006 * t * t;
    double half_thickness = 0.0050 + 0.0040 * (1.0 - t * t);
    return fabs(y - arch) <= half_thickness;
}

/* Puts one skin vertex (or one copy of a split one) into its groups. */
static void classify(builder *b, const face_grid *g, const detail *d, uint32_t v, int row, int off,
                     int copy, int side)
{
    double x = fabs(b->xyz[3 * v]), y = b->xyz[3 * v + 1];
    double dx = fabs(x - EYE_X);
    int k = row - g->row_eye, m = row - g->row_mouth;
    int in_mouth = off <= g->col_mouth;
    add_member(b, G_SKIN, v, 1.0);
    double jaw;
    if (m == 0 && in_mouth)
        jaw = copy == 0 ? 0.0 : lower_lip_jaw_weight(x); /* the corners get 1/2 */
    else
        jaw = jaw_weight(x, y);
    add_member(b, G_JAW, v, jaw);
    add_member(b, G_MAXILLA, v, 1.0 - jaw);
    if (in_mouth && ((m == 0 && copy != 1) || m == 1))
        add_member(b, G_LIPS_UPPER, v, 1.0);
    if (in_mouth && ((m == 0 && copy != 0) || m == -1))
        add_member(b, G_LIPS_LOWER, v, 1.0);
    if (y < -0.088 && x < 0.032)
        add_member(b, G_CHIN, v, 1.0);
    if (x < 0.021 && y > Y_NOSE_BASE - 0.004 && y < 0.008)
        add_member(b, G_NOSE, v, 1.0);
    if (y > Y_BROW + 0.012)
        add_member(b, G_FOREHEAD, v, 1.0);
    add_member(b, G_LID_FREE, v, dx < LID_A ? lid_margin_freedom(d, dx, k) : 1.0);
    if (x > 0.0 || off > 0) {
        /* The lids span the columns strictly between the corners. */
        int in_eye = off > g->col_eye_inner && off < g->col_eye_outer;
        if (in_eye && copy != 1)
            add_member(b, G_EYELID_UPPER + side, v, lid_weight(d, dx, k));
        if (in_eye && ((k == 0 && copy == 1) || (k < 0 && -k <= d->lid_down)))
            add_member(b, G_EYELID_LOWER + side, v, 1.0);
        if (in_brow(x, y))
            add_member(b, G_BROW + side, v, 1.0);
        if (x > 0.024 && x < 0.066 && y > -0.062 && y < -0.012)
            add_member(b, G_CHEEK + side, v, 1.0);
    }
}

/* The column offset (0 .. half) whose u * W(y) is nearest to |x| = target on the given row. */
static int nearest_column(const face_grid *g, int row, double target, int lo, int hi)
{
    int best = lo;
    for (int off = lo; off <= hi; off++)
        if (fabs(g->col_u[off] * half_width(g->row_y[row]) - target) <
            fabs(g->col_u[best] * half_width(g->row_y[row]) - target))
            best = off;
    return best;
}

static void build(builder *b, const face_grid *g, const detail *d)
{
    uint32_t *upper = b->upper, *lower = b->lower;
    /* Vertices, row by row; a split vertex's lower copy right after its upper one. */
    for (int row = 0; row < g->rows; row++) {
        for (int col = 0; col < g->cols; col++) {
            int off = col < g->centre ? g->centre - col : col - g->centre;
            double sign = col < g->centre ? -1.0 : 1.0;
            int side = col < g->centre ? 1 : 0;
            int split = is_split(g, row, off);
            for (int copy = 0; copy <= split; copy++) {
                double p[3];
                skin_point(g, d, row, off, copy, p);
                uint32_t v =
                    add_vertex(b, sign * p[0], p[1], p[2], SKIN_UV_WIDTH * col / (g->cols - 1),
                               (double)row / (g->rows - 1));
                classify(b, g, d, v, row, off, split ? copy : -1, side);
                (copy ? lower : upper)[row * g->cols + col] = v;
                if (!split)
                    lower[row * g->cols + col] = v;
            }
        }
    }
    /* Quads: the bottom edge uses the upper copies of a split row, the top edge the lower ones,
     * so nothing bridges a slit. */
    for (int row = 0; row + 1 < g->rows; row++) {
        for (int col = 0; col + 1 < g->cols; col++) {
            int at = row * g->cols + col, above = at + g->cols;
            const uint32_t q[4] = {upper[at], upper[at + 1], lower[above + 1], lower[above]};
            add_polygon(b, 4, q, 0);
        }
    }
    for (int side = 0; side < 2; side++) {
        double sign = side ? -1.0 : 1.0;
        int dir = side ? -1 : 1, c = g->centre;
        b->landmark[L_EYE_CENTRE + side] =
            add_eyeball(b, g, sign, d->eyeball_segments, G_EYEBALL + side);
        int mouth = g->row_mouth * g->cols, eye = g->row_eye * g->cols;
        b->landmark[L_MOUTH_CORNER + side] = upper[mouth + c + dir * g->col_mouth];
        b->landmark[L_EYE_INNER + side] = upper[eye + c + dir * g->col_eye_inner];
        b->landmark[L_EYE_OUTER + side] = upper[eye + c + dir * g->col_eye_outer];
        int mid = nearest_column(g, g->row_eye, EYE_X, g->col_eye_inner + 1, g->col_eye_outer - 1);
        b->landmark[L_EYELID_UPPER_MID + side] = upper[eye + c + dir * mid];
        b->landmark[L_EYELID_LOWER_MID + side] = lower[eye + c + dir * mid];
        int brow_row = g->row_eye + d->rows[3], half = g->centre;
        int brow = brow_row * g->cols;
        b->landmark[L_BROW_INNER + side] =
            upper[brow + c + dir * nearest_column(g, brow_row, 0.016, 0, half)];
        b->landmark[L_BROW_OUTER + side] =
            upper[brow + c + dir * nearest_column(g, brow_row, 0.050, 0, half)];
    }
    int c = g->centre;
    b->landmark[L_LIP_UPPER_MID] = upper[g->row_mouth * g->cols + c];
    b->landmark[L_LIP_LOWER_MID] = lower[g->row_mouth * g->cols + c];
    /* The nose tip and chin: the most forward vertex of the centre column in their stretch. */
    int tip = g->row_mouth + 1, chin = 0, bridge = g->row_eye, top = g->row_eye;
    for (int row = 0; row < g->rows; row++) {
        uint32_t v = upper[row * g->cols + c];
        double y = g->row_y[row], z = b->xyz[3 * v + 2];
        if (y > Y_NOSE_BASE - 0.006 && y < Y_EYE && z > b->xyz[3 * upper[tip * g->cols + c] + 2])
            tip = row;
        if (y < -0.088 && z > b->xyz[3 * upper[chin * g->cols + c] + 2])
            chin = row;
        if (fabs(y - Y_NOSE_BRIDGE) < fabs(g->row_y[bridge] - Y_NOSE_BRIDGE))
            bridge = row;
        if (fabs(y - 0.060) < fabs(g->row_y[top] - 0.060))
            top = row;
    }
    b->landmark[L_NOSE_TIP] = upper[tip * g->cols + c];
    b->landmark[L_CHIN] = upper[chin * g->cols + c];
    b->landmark[L_NOSE_BRIDGE] = upper[bridge * g->cols + c];
    b->landmark[L_FOREHEAD] = upper[top * g->cols + c];
}

void fm_builtin_face_desc_default(fm_builtin_face_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
}

/* Takes the builder's arrays, sized generously from the grid: every grid point could be split,
 * and a polygon has at most 4 corners. */
static void plan_builder(fm__layout *l, builder *b, const face_grid *g, const detail *d)
{
    size_t grid = (size_t)g->rows * (size_t)g->cols;
    size_t eyeball = 1 + 4 * (size_t)d->eyeball_segments;
    size_t vertices = 2 * grid + 2 * eyeball;
    size_t polygons = grid + 2 * 4 * (size_t)d->eyeball_segments;
    FM_LAYOUT_TAKE(l, b->xyz, 3 * vertices);
    FM_LAYOUT_TAKE(l, b->uv, 2 * vertices);
    FM_LAYOUT_TAKE(l, b->corner_uvs, 2 * 4 * polygons);
    FM_LAYOUT_TAKE(l, b->upper, grid);
    FM_LAYOUT_TAKE(l, b->lower, grid);
    FM_LAYOUT_TAKE(l, b->sizes, polygons);
    FM_LAYOUT_TAKE(l, b->indices, 4 * polygons);
    for (int i = 0; i < G_COUNT; i++) {
        FM_LAYOUT_TAKE(l, b->members[i], vertices);
        FM_LAYOUT_TAKE(l, b->weights[i], vertices);
    }
}

/* The generated face as a mesh descriptor; groups and landmarks receive its arrays. */
static void describe_mesh(builder *b, fm_vertex_group_desc *groups, fm_landmark_desc *landmarks,
                          fm_mesh_desc *md)
{
    for (int i = 0; i < G_COUNT; i++) {
        groups[i].name = GROUP_NAMES[i];
        groups[i].vertices = b->members[i];
        groups[i].weights = b->weights[i];
        groups[i].count = b->member_count[i];
    }
    for (int i = 0; i < L_COUNT; i++) {
        landmarks[i].name = LANDMARK_NAMES[i];
        landmarks[i].vertex = b->landmark[i];
    }
    for (uint32_t i = 0; i < b->index_count; i++) {
        b->corner_uvs[2 * i + 0] = b->uv[2 * b->indices[i] + 0];
        b->corner_uvs[2 * i + 1] = b->uv[2 * b->indices[i] + 1];
    }
    fm_mesh_desc_default(md);
    md->vertex_count = b->vertex_count;
    md->positions = b->xyz;
    md->polygon_count = b->polygon_count;
    md->polygon_sizes = b->sizes;
    md->indices = b->indices;
    md->index_count = b->index_count;
    md->corner_uvs = b->corner_uvs;
    md->groups = groups;
    md->group_count = G_COUNT;
    md->landmarks = landmarks;
    md->landmark_count = L_COUNT;
}

fm_result fm_builtin_face_create(const fm_builtin_face_desc *desc, fm_mesh **out, fm_error *err)
{
    static const char fn[] = "fm_builtin_face_create";
    if (out)
        *out = NULL;
    if (!out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out must not be NULL", fn);
    fm_builtin_face_desc fd;
    fm_builtin_face_desc_default(&fd);
    fm_result r = fm__desc_read(err, fn, "desc", &fd, sizeof fd, desc);
    if (r != FM_OK)
        return r;
    if (fd.detail > DETAIL_LEVELS)
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: detail must be 0 (default), 1, 2 or 3 (got %u)", fn,
                        (unsigned)fd.detail);
    const detail *d = &DETAILS[fd.detail == 0 ? DEFAULT_DETAIL - 1 : fd.detail - 1];
    face_grid g;
    grid_init(&g, d);
    fm_allocator a;
    fm__allocator_resolve(fd.allocator, &a);

    builder b;
    memset(&b, 0, sizeof b);
    fm__layout l = fm__layout_sizing();
    plan_builder(&l, &b, &g, d);
    size_t size = l.size;
    void *scratch = fm__alloc(&a, size);
    if (!scratch)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory (%zu bytes)", fn, size);
    l = fm__layout_over(scratch);
    plan_builder(&l, &b, &g, d);
    build(&b, &g, d);

    fm_vertex_group_desc groups[G_COUNT];
    fm_landmark_desc landmarks[L_COUNT];
    fm_mesh_desc md;
    describe_mesh(&b, groups, landmarks, &md);
    md.allocator = fd.allocator;
    fm_error inner;
    r = fm_mesh_create(&md, out, &inner);
    fm__free(&a, scratch, size);
    if (r != FM_OK) /* the generated mesh is valid: only memory can run out here */
        return fm__fail_from(err, r, fn, &inner);
    fm__ok(err);
    return FM_OK;
}
