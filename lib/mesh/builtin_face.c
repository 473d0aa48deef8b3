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
 * Behind the skin, in this order in the vertex list: the two eyeballs (spheres whose front pole
 * is the pupil), the upper and lower teeth (closed bands along a dental arch), the tongue (a
 * closed mound on the floor of the mouth), the mouth cavity (a pouch open toward the lips, its
 * inside facing the viewer) and the back of the head (the skin's outer boundary lofted back into
 * a rounded skull and down into a neck, so the head is closed behind, then a socket ring
 * behind each eye).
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
#define EYEBALL_SCALE 0.955 /* the pupil lies on the lid surface shrunk by this */
/* The eyeball: a sphere whose front pole is the pupil. The pupil sits only 0.56 mm inside the
 * lid surface (LID_B = 12.5 mm about its axis), and the lower lid's polygons, chords across
 * 0.6 rad of it, come 0.56 mm further in: the radius is the largest that keeps those polygons
 * outside the sphere by 1.5% of its radius (what two gaze rotations added together may stray)
 * and the lid surface and the skin's vertices by more than 3%. */
#define EYEBALL_RADIUS 0.0105
#define PUPIL_RADIUS 0.0020
#define IRIS_RADIUS 0.0060
/* So small a sphere leaves the corners of the opening (out to EYE_HALF_WIDTH) uncovered: behind
 * each eye a socket, a flat ring from inside the eyeball's silhouette out beyond the lids, closes
 * the way into the head there. It lies SOCKET_BEHIND behind the eyeball's centre, where the
 * sphere is narrower than the ring's inner edge even through its polygons. */
#define SOCKET_BEHIND 0.0030
#define SOCKET_INNER 0.0090
#define SOCKET_OUTER_X 0.0240
#define SOCKET_OUTER_Y 0.0140

#define MOUTH_HALF_WIDTH 0.025

/* Texture coordinates: the skin grid fills [0, SKIN_UV_WIDTH] x [0, 1], the eyes are discs to
 * its right. */
#define SKIN_UV_WIDTH 0.8
#define EYE_UV_U 0.9
#define EYE_UV_V_LEFT 0.85
#define EYE_UV_V_RIGHT 0.6
#define EYE_UV_RADIUS 0.09
#define PART_UV_U0 0.82 /* the other parts: strips below the eyes' discs, u in [0.82, 0.98] */
#define PART_UV_U1 0.98
#define CHIN_ROUND 0.016  /* how far the outline rises at the sides of the chin */
#define CROWN_ROUND 0.018 /* and falls at the sides of the forehead */

/* Teeth: each row a band along the arch z = z_front - TEETH_ARCH_CURVE * x^2, out to
 * |x| = TEETH_HALF_WIDTH, with a cross-section of four corners (labial and lingual at the gum,
 * labial and lingual at the biting edge). The upper edge lies just below the mouth line, the
 * lower one just behind and below it. */
#define TEETH_HALF_WIDTH 0.028
#define TEETH_ARCH_CURVE 26.0
#define TEETH_UPPER_Z 0.0125 /* labial face at the middle */
#define TEETH_UPPER_EDGE (Y_MOUTH - 0.0030)
#define TEETH_UPPER_GUM (Y_MOUTH + 0.0095)
#define TEETH_LOWER_Z (TEETH_UPPER_Z - 0.0030)
#define TEETH_LOWER_EDGE (Y_MOUTH - 0.0035)
#define TEETH_LOWER_GUM (Y_MOUTH - 0.0135)
#define TEETH_DEPTH 0.0070      /* labial to lingual at the gum */
#define TEETH_EDGE_DEPTH 0.0018 /* at the biting edge */

/* Tongue: a mound on the floor of the mouth, its tip just behind the lower incisors. */
#define TONGUE_FLOOR (Y_MOUTH - 0.0140)
#define TONGUE_HEIGHT 0.0100
#define TONGUE_TIP_Z (-0.0010)
#define TONGUE_LENGTH 0.0480
#define TONGUE_HALF_WIDTH 0.0190
#define TONGUE_TIP_ROUND 0.0080 /* how far the sides of the tip lie behind its middle */

/* Mouth cavity: a pouch whose rim, a rounded rectangle about the mouth, lies CAVITY_GAP behind
 * the skin, and whose rings shrink back to a pole deep behind, low (the throat), so that the
 * palate slopes down over the tongue. */
#define CAVITY_HALF_WIDTH 0.040
#define CAVITY_TOP (Y_MOUTH + 0.016)
#define CAVITY_BOTTOM (Y_MOUTH - 0.026)
#define CAVITY_SQUARENESS 0.6 /* exponent of the rim's superellipse (1: an ellipse) */
#define CAVITY_GAP 0.0035
#define CAVITY_BACK_Z (-0.085)
#define CAVITY_POLE_Y (Y_MOUTH - 0.012)
#define CAVITY_JAW_BAND 0.024 /* width of the jaw weights' ramp between the maxilla and jaw */

/* Back of the head: a skull, a jaw and a neck blended into one surface that every ray from
 * HEAD_CENTRE crosses once. Each boundary vertex of the skin turns, seen from that centre, along
 * a great circle toward the pole direction (back and a little up), and the rings lie where
 * those rays meet the surface. */
#define HEAD_CENTRE_Y (-0.045)
#define HEAD_CENTRE_Z (-0.100)
#define HEAD_POLE_UP 0.15   /* radians above the horizontal, toward the back */
#define HEAD_BLEND 0.012    /* how far the parts' surfaces round into each other */
#define NAPE_BLEND 0.030    /* and how much further the neck into the skull behind */
#define SKULL_BELOW 0.080   /* depth of the skull below its centre */
#define MERIDIAN_SAMPLES 48 /* steps at which a meridian's length is measured */
#define RING_SPREAD 0.45    /* how much closer the rings lie near the face than halfway */
#define RING_SMOOTHING 24   /* passes of smoothing along each ring */
#define HEAD_FADE 0.50      /* share of each meridian over which it leaves the skin's edge */
#define HEAD_JAW_RINGS 2.5  /* rings over which the jaw weights fade behind the chin */

/* Detail levels: intervals of the grid between knots. Rows: chin-mouth, mouth-nose base,
 * nose base-eye, eye-brow, brow-top. Columns (each half): centre-eye inner corner, eye inner
 * corner-mouth corner, mouth corner-eye outer corner, eye outer corner-ear. Lid rows: how many
 * rows above and below the eye line lie fully on the lid surface. */
typedef struct detail {
    int rows[5];
    int cols[4];
    int lid_up, lid_down;
    int eyeball_segments;
    int eyeball_back_rings;            /* rings behind the equator */
    int teeth_stations;                /* stations along each half of a row of teeth */
    int tongue_rows, tongue_cols;      /* along (tip to root) and across each half */
    int cavity_rings, cavity_segments; /* rings from the rim back; segments a multiple of 4 */
    int head_rings;
} detail;

#define DETAIL_LEVELS 3
#define DEFAULT_DETAIL 2 /* what detail 0 gives */

static const detail DETAILS[DETAIL_LEVELS] = {
    {{5, 3, 6, 4, 6}, {3, 1, 3, 3}, 2, 1, 12, 3, 6, 5, 4, 4, 24, 6},
    {{7, 4, 8, 5, 8}, {4, 2, 4, 4}, 2, 1, 16, 4, 8, 6, 5, 5, 32, 8},
    {{9, 5, 9, 6, 9}, {5, 2, 5, 5}, 3, 1, 20, 5, 10, 7, 6, 6, 40, 10},
};

/* ---- small math -------------------------------------------------------------------------- */

static int iabs(int i) { return i < 0 ? -i : i; }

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
    G_TEETH_UPPER,
    G_TEETH_LOWER,
    G_TONGUE,
    G_MOUTH_CAVITY,
    G_HEAD_BACK,
    G_JAW_BONE,
    G_EYE_SOCKET, /* _l, then _r at +1 */
    G_EYE_SOCKET_R,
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
    "teeth_upper",
    "teeth_lower",
    "tongue",
    "mouth_cavity",
    "head_back",
    "jaw_bone",
    "eye_socket_l",
    "eye_socket_r",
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
    L_TEETH_UPPER_MID,
    L_TEETH_LOWER_MID,
    L_TONGUE_TIP,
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
    "forehead",           "teeth_upper_mid",    "teeth_lower_mid",
    "tongue_tip",
};

/* The generator's working arrays, one allocation (plan_builder). */
typedef struct builder {
    uint32_t vertex_count;
    float *xyz;
    float *uv;               /* per vertex; every corner of a vertex shares it */
    float *corner_uvs;       /* per corner, for the mesh */
    uint32_t *upper, *lower; /* per grid point: its vertex, or a split one's upper/lower copy */
    uint32_t *loop;          /* the skin's outer boundary, in order */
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

/* Adds the eyeball of one eye, a sphere of EYEBALL_RADIUS: the pupil (its front pole, on the lid
 * surface shrunk to EYEBALL_SCALE), rings at the pupil's and the iris's edge, rings out to the
 * equator and behind it, and the back pole. In texture space the front half is the eye's disc,
 * rings evenly spaced out to the equator on its rim; the back half lies on the rim. Returns the
 * pupil vertex. */
static uint32_t add_eyeball(builder *b, const face_grid *g, const detail *d, double sign, int group)
{
    const int segments = d->eyeball_segments, back = d->eyeball_back_rings;
    const int rings = 4 + back; /* pupil, iris, two to the equator, then behind it */
    const double front_z = g->lid_cz + LID_B * EYEBALL_SCALE;
    const double cz = front_z - EYEBALL_RADIUS;
    const double uv_u = EYE_UV_U, uv_v = sign > 0.0 ? EYE_UV_V_LEFT : EYE_UV_V_RIGHT;
    const double iris = asin(IRIS_RADIUS / EYEBALL_RADIUS), equator = 0.5 * FM_PI;
    uint32_t pupil = add_vertex(b, sign * EYE_X, Y_EYE, front_z, uv_u, uv_v);
    add_member(b, group, pupil, 1.0);
    uint32_t first = b->vertex_count;
    for (int ring = 0; ring < rings; ring++) {
        double theta, r; /* polar angle from the front, radius in texture space */
        if (ring == 0) {
            theta = asin(PUPIL_RADIUS / EYEBALL_RADIUS);
            r = 0.25 * EYE_UV_RADIUS;
        } else if (ring == 1) {
            theta = iris;
            r = 0.5 * EYE_UV_RADIUS;
        } else if (ring < 4) {
            theta = iris + (equator - iris) * (ring - 1) / 2.0;
            r = EYE_UV_RADIUS * (0.5 + 0.25 * (ring - 1));
        } else {
            theta = equator + equator * (ring - 3) / (back + 1.0);
            r = EYE_UV_RADIUS;
        }
        for (int s = 0; s < segments; s++) {
            double phi = 2.0 * FM_PI * s / segments;
            double ex = EYEBALL_RADIUS * sin(theta) * cos(phi);
            double ey = EYEBALL_RADIUS * sin(theta) * sin(phi);
            uint32_t v =
                add_vertex(b, sign * (EYE_X + ex), Y_EYE + ey, cz + EYEBALL_RADIUS * cos(theta),
                           uv_u + sign * r * cos(phi), uv_v + r * sin(phi));
            add_member(b, group, v, 1.0);
        }
    }
    uint32_t pole =
        add_vertex(b, sign * EYE_X, Y_EYE, cz - EYEBALL_RADIUS, uv_u + sign * EYE_UV_RADIUS, uv_v);
    add_member(b, group, pole, 1.0);
    /* Outward: counter-clockwise seen from outside (the mirror image for the right eye). */
    int flip = sign < 0.0;
    for (int s = 0; s < segments; s++) {
        uint32_t a = first + (uint32_t)s, c = first + (uint32_t)((s + 1) % segments);
        const uint32_t fan[3] = {pupil, a, c};
        add_polygon(b, 3, fan, flip);
        for (uint32_t ring = 0; ring + 1 < (uint32_t)rings; ring++) {
            uint32_t in0 = a + ring * (uint32_t)segments, in1 = c + ring * (uint32_t)segments;
            const uint32_t quad[4] = {in0, in0 + (uint32_t)segments, in1 + (uint32_t)segments, in1};
            add_polygon(b, 4, quad, flip);
        }
        uint32_t last = (uint32_t)(rings - 1) * (uint32_t)segments;
        const uint32_t cap[3] = {a + last, pole, c + last};
        add_polygon(b, 3, cap, flip);
    }
    return pupil;
}

/* Adds one row of teeth: a closed band of 2 * teeth_stations + 1 cross-sections along the arch,
 * four corners each (0 labial at the gum, 1 labial at the edge, 2 lingual at the edge, 3
 * lingual at the gum), capped at both ends. Returns the middle of the labial biting edge. */
static uint32_t add_teeth(builder *b, const detail *d, int lower)
{
    const int n = d->teeth_stations;
    const double z_front = lower ? TEETH_LOWER_Z : TEETH_UPPER_Z;
    const double edge = lower ? TEETH_LOWER_EDGE : TEETH_UPPER_EDGE;
    const double gum = lower ? TEETH_LOWER_GUM : TEETH_UPPER_GUM;
    /* inward offsets from the labial face, and heights, of the four corners */
    const double depth[4] = {0.0, 0.0004, 0.0004 + TEETH_EDGE_DEPTH, TEETH_DEPTH};
    const double height[4] = {gum, edge, edge, gum};
    const double v0 = lower ? 0.37 : 0.42;
    const int group = lower ? G_TEETH_LOWER : G_TEETH_UPPER;
    uint32_t first = b->vertex_count;
    for (int s = -n; s <= n; s++) {
        double sign = s < 0 ? -1.0 : 1.0, x = TEETH_HALF_WIDTH * iabs(s) / n;
        double z = z_front - TEETH_ARCH_CURVE * x * x;
        double nx = 2.0 * TEETH_ARCH_CURVE * x, nz = 1.0, len = hypot(nx, nz);
        for (int c = 0; c < 4; c++) {
            double u = PART_UV_U0 + (PART_UV_U1 - PART_UV_U0) * (s + n) / (2.0 * n);
            uint32_t v = add_vertex(b, sign * (x - depth[c] * nx / len), height[c],
                                    z - depth[c] * nz / len, u, v0 + 0.01 * c);
            add_member(b, group, v, 1.0);
            add_member(b, G_JAW_BONE, v, lower ? 1.0 : 0.0);
        }
    }
    /* The section runs down the front for the upper row and up it for the lower one. */
    int flip = lower;
    for (int s = 0; s < 2 * n; s++) {
        uint32_t at = first + 4 * (uint32_t)s;
        for (uint32_t c = 0; c < 4; c++) {
            uint32_t c1 = (c + 1) % 4;
            const uint32_t quad[4] = {at + c, at + c1, at + 4 + c1, at + 4 + c};
            add_polygon(b, 4, quad, flip);
        }
    }
    uint32_t last = first + 4 * (uint32_t)(2 * n);
    const uint32_t cap_l[4] = {last, last + 1, last + 2, last + 3};
    const uint32_t cap_r[4] = {first + 3, first + 2, first + 1, first};
    add_polygon(b, 4, cap_l, flip);
    add_polygon(b, 4, cap_r, flip);
    return first + 4 * (uint32_t)n + 1;
}

/* Height profile of the tongue along it, w from the tip (0) to the root (1): rising steeply
 * behind the tip. */
static double tongue_profile(double w) { return pow(sin(FM_PI * w), 0.6); }

/* Adds the tongue: a top sheet over a grid (rows from the tip back, columns across), whose rim
 * lies on the floor of the mouth, and a bottom sheet under its interior, sharing the rim.
 * Returns the tip: the middle of the first row behind the rim. */
static uint32_t add_tongue(builder *b, const detail *d)
{
    const int rows = d->tongue_rows, half = d->tongue_cols, cols = 2 * half + 1;
    uint32_t first = b->vertex_count, tip = 0;
    for (int sheet = 0; sheet < 2; sheet++) {
        for (int j = 0; j <= rows; j++) {
            for (int i = -half; i <= half; i++) {
                int rim = j == 0 || j == rows || iabs(i) == half;
                if (sheet == 1 && rim)
                    continue;
                double w = pow((double)j / rows, 1.6), u = (double)iabs(i) / half;
                double sign = i < 0 ? -1.0 : 1.0;
                double hw = TONGUE_HALF_WIDTH * (0.6 + 0.4 * smooth01(w / 0.35));
                double z = TONGUE_TIP_Z - w * TONGUE_LENGTH - TONGUE_TIP_ROUND * u * u * (1.0 - w);
                double rise = sqrt(1.0 - u * u) * tongue_profile(w);
                double y = TONGUE_FLOOR + (sheet ? -0.35 : 1.0) * TONGUE_HEIGHT * rise;
                uint32_t v =
                    add_vertex(b, sign * u * hw, y, z,
                               PART_UV_U0 + (PART_UV_U1 - PART_UV_U0) * (i + half) / (2.0 * half),
                               0.26 + 0.10 * j / rows);
                add_member(b, G_TONGUE, v, 1.0);
                add_member(b, G_JAW_BONE, v, 1.0);
                if (sheet == 0 && j == 1 && i == 0)
                    tip = v;
            }
        }
    }
    /* Vertex of grid point (i + half, j) on a sheet: the bottom's interior follows the top. */
    const uint32_t top = first, bottom = first + (uint32_t)(cols * (rows + 1));
#define TONGUE_AT(sheet, i, j)                                                                     \
    ((sheet) && (j) > 0 && (j) < rows && (i) > 0 && (i) < cols - 1                                 \
         ? bottom + (uint32_t)(((j)-1) * (cols - 2) + (i)-1)                                       \
         : top + (uint32_t)((j)*cols + (i)))
    for (int sheet = 0; sheet < 2; sheet++)
        for (int j = 0; j < rows; j++)
            for (int i = 0; i + 1 < cols; i++) {
                const uint32_t quad[4] = {TONGUE_AT(sheet, i, j), TONGUE_AT(sheet, i + 1, j),
                                          TONGUE_AT(sheet, i + 1, j + 1),
                                          TONGUE_AT(sheet, i, j + 1)};
                add_polygon(b, 4, quad, sheet); /* the top faces up, the bottom down */
            }
#undef TONGUE_AT
    return tip;
}

/* How much a vertex of the mouth cavity at (|x|, y), psi of the way from the rim to the pole
 * (0 .. pi / 2), follows the jaw: like the skin's weights beside the mouth (a line from the
 * mouth corner up toward the ear), but a smooth ramp across the mouth line too, since the pouch
 * has no slit. Toward the pole, where the rings crowd together, it rises to 1: the throat goes
 * with the jaw, as the tongue on its floor does. */
static double cavity_jaw_weight(double x, double y, double psi)
{
    double sx = x > MOUTH_HALF_WIDTH ? x - MOUTH_HALF_WIDTH : 0.0;
    double w = smooth01(0.5 + (Y_MOUTH + 0.45 * sx - y) / (CAVITY_JAW_BAND + 0.45 * sx));
    double back = sin(psi) * sin(psi);
    return w + (1.0 - w) * back;
}

/* Adds the mouth cavity: rings from the rim (a superellipse about the mouth, CAVITY_GAP behind
 * the skin) shrinking back to a pole, wound so that their front faces into the pouch. */
static void add_cavity(builder *b, const detail *d)
{
    const int rings = d->cavity_rings, m_count = d->cavity_segments;
    const double yc = 0.5 * (CAVITY_TOP + CAVITY_BOTTOM), ry = 0.5 * (CAVITY_TOP - CAVITY_BOTTOM);
    uint32_t first = b->vertex_count;
    for (int k = 0; k < rings; k++) {
        /* closer together toward the pole, so its fan is small */
        double psi = 0.5 * FM_PI * pow((double)k / rings, 0.7);
        for (int m = 0; m < m_count; m++) {
            /* The angle about the mouth from the +x side, computed on the +x half (the index
             * of its mirror image) so the two halves mirror exactly. */
            int right = 4 * m > m_count && 4 * m < 3 * m_count;
            int canon = right ? (m_count / 2 - m + m_count) % m_count : m;
            double gamma = 2.0 * FM_PI * canon / m_count;
            double c = 4 * canon == m_count || 4 * canon == 3 * m_count ? 0.0 : fabs(cos(gamma));
            double s = canon == 0 ? 0.0 : sin(gamma);
            double x = CAVITY_HALF_WIDTH * pow(c, CAVITY_SQUARENESS);
            double y = yc + (s < 0.0 ? -ry : ry) * pow(fabs(s), CAVITY_SQUARENESS);
            double z = skin_depth(x, y, x / half_width(y)) - CAVITY_GAP;
            x *= cos(psi);
            y = CAVITY_POLE_Y + (y - CAVITY_POLE_Y) * cos(psi);
            z += (CAVITY_BACK_Z - z) * sin(psi);
            uint32_t v = add_vertex(b, right ? -x : x, y, z,
                                    PART_UV_U0 + (PART_UV_U1 - PART_UV_U0) * m / m_count,
                                    0.14 + 0.10 * k / rings);
            add_member(b, G_MOUTH_CAVITY, v, 1.0);
            add_member(b, G_JAW_BONE, v, cavity_jaw_weight(x, y, psi));
        }
    }
    uint32_t pole =
        add_vertex(b, 0.0, CAVITY_POLE_Y, CAVITY_BACK_Z, 0.5 * (PART_UV_U0 + PART_UV_U1), 0.24);
    add_member(b, G_MOUTH_CAVITY, pole, 1.0);
    add_member(b, G_JAW_BONE, pole, 1.0);
    for (int k = 0; k < rings; k++)
        for (int m = 0; m < m_count; m++) {
            uint32_t a = first + (uint32_t)(k * m_count + m);
            uint32_t c = first + (uint32_t)(k * m_count + (m + 1) % m_count);
            if (k + 1 < rings) {
                const uint32_t quad[4] = {a, c, c + (uint32_t)m_count, a + (uint32_t)m_count};
                add_polygon(b, 4, quad, 0);
            } else {
                const uint32_t fan[3] = {a, c, pole};
                add_polygon(b, 3, fan, 0);
            }
        }
}

/* Adds the socket behind one eye: a ring of eyeball_segments vertices just inside the eyeball's
 * silhouette and one on an ellipse beyond the lids, facing the viewer. Part of the head's shell
 * (head_back) and its own group eye_socket_<side>. */
static void add_socket(builder *b, const face_grid *g, const detail *d, double sign)
{
    const int segments = d->eyeball_segments;
    const double z = g->lid_cz + LID_B * EYEBALL_SCALE - EYEBALL_RADIUS - SOCKET_BEHIND;
    uint32_t first = b->vertex_count;
    for (int ring = 0; ring < 2; ring++)
        for (int s = 0; s < segments; s++) {
            double phi = 2.0 * FM_PI * s / segments;
            double rx = ring ? SOCKET_OUTER_X : SOCKET_INNER;
            double ry = ring ? SOCKET_OUTER_Y : SOCKET_INNER;
            double r = (ring ? 0.05 : 0.05 * SOCKET_INNER / SOCKET_OUTER_X);
            uint32_t v =
                add_vertex(b, sign * (EYE_X + rx * cos(phi)), Y_EYE + ry * sin(phi), z,
                           0.5 * (PART_UV_U0 + PART_UV_U1) + r * cos(phi), 0.065 + r * sin(phi));
            add_member(b, G_HEAD_BACK, v, 1.0);
            add_member(b, G_EYE_SOCKET + (sign < 0.0), v, 1.0);
        }
    int flip = sign < 0.0;
    for (int s = 0; s < segments; s++) {
        uint32_t a = first + (uint32_t)s, c = first + (uint32_t)((s + 1) % segments);
        const uint32_t quad[4] = {a, a + (uint32_t)segments, c + (uint32_t)segments, c};
        add_polygon(b, 4, quad, flip);
    }
}

/* The skin's outer boundary as one loop: the chin row from the right ear to the left, up the
 * left ear column, the top row back to the right, down the right ear column. Returns its
 * length. */
static int boundary_loop(const face_grid *g, const uint32_t *upper, uint32_t *loop)
{
    int n = 0;
    for (int col = 0; col < g->cols; col++)
        loop[n++] = upper[col];
    for (int row = 1; row < g->rows; row++)
        loop[n++] = upper[row * g->cols + g->cols - 1];
    for (int col = g->cols - 2; col >= 0; col--)
        loop[n++] = upper[(g->rows - 1) * g->cols + col];
    for (int row = g->rows - 2; row > 0; row--)
        loop[n++] = upper[row * g->cols];
    return n;
}

/* Roughly the distance outside a superellipsoid of centre c, semi-axes r and exponent 3 or 4
 * (negative inside). */
static double blob(const double p[3], const double c[3], const double r[3], int exponent)
{
    double s = 0.0, rmin = fmin(r[0], fmin(r[1], r[2]));
    for (int i = 0; i < 3; i++) {
        double a = fabs(p[i] - c[i]) / r[i];
        s += exponent == 3 ? a * a * a : (a * a) * (a * a);
    }
    return ((exponent == 3 ? cbrt(s) : sqrt(sqrt(s))) - 1.0) * rmin;
}

/* The smaller of a and b, rounded over a width w: a union that leaves no crease. */
static double blend_min(double a, double b, double w)
{
    double h = 0.5 + 0.5 * (b - a) / w;
    h = h < 0.0 ? 0.0 : (h > 1.0 ? 1.0 : h);
    return b + (a - b) * h - w * h * (1.0 - h);
}

/* The head's shape, negative inside: a boxy skull, widest a little behind the ears and fuller
 * above its centre than below, so the back of the head bulges over the neck; the jaw, flat
 * underneath and narrowing toward the chin; a neck, an upright rounded cylinder set back under
 * the jaw. */
static double head_shape(const double p[3])
{
    static const double skull_c[3] = {0.0, -0.005, -0.105}, skull_r[3] = {0.077, 0.105, 0.095};
    static const double jaw_c[3] = {0.0, -0.082, -0.055}, jaw_r[3] = {0.064, 0.042, 0.058};
    static const double neck_c[3] = {0.0, -0.110, -0.104}, neck_r[3] = {0.057, 0.106, 0.058};
    double skull_q[3] = {p[0], p[1], p[2]};
    if (p[1] < skull_c[1]) /* the skull's lower half is shallower: it ends above the nape */
        skull_q[1] = skull_c[1] + (p[1] - skull_c[1]) * (skull_r[1] / SKULL_BELOW);
    double skull = blob(skull_q, skull_c, skull_r, 3);
    double jaw_q[3] = {p[0], p[1], p[2]};
    jaw_q[0] *= jaw_r[0] / (0.026 + (jaw_r[0] - 0.026) * smooth01(-p[2] / 0.085));
    double jaw = blob(jaw_q, jaw_c, jaw_r, 4);
    double dx = p[0] / neck_r[0], dz = (p[2] - neck_c[2]) / neck_r[2];
    double dy = (p[1] - neck_c[1]) / neck_r[1];
    double across = dx * dx + dz * dz;
    double neck = (sqrt(sqrt(across * across + (dy * dy) * (dy * dy))) - 1.0) * neck_r[0];
    /* the throat meets the jaw in a firm angle, the nape the skull in a broad curve */
    double nape = HEAD_BLEND + NAPE_BLEND * smooth01((-p[2] - 0.090) / 0.060);
    return blend_min(blend_min(skull, jaw, HEAD_BLEND), neck, nape);
}

/* How far from HEAD_CENTRE along the unit direction d the head's surface lies. */
static double head_radius(const double d[3])
{
    double lo = 0.0, hi = 0.4;
    for (int i = 0; i < 36; i++) { /* to 0.4 m / 2^36, well under a float's step */
        double mid = 0.5 * (lo + hi);
        const double p[3] = {mid * d[0], HEAD_CENTRE_Y + mid * d[1], HEAD_CENTRE_Z + mid * d[2]};
        if (head_shape(p) < 0.0)
            lo = mid;
        else
            hi = mid;
    }
    return 0.5 * (lo + hi);
}

/* A meridian of the back of the head: from the skin's edge vertex, at the unit direction d0
 * from HEAD_CENTRE (x made positive: sign is the side's) and offset0 outside the head's surface,
 * along the great circle an angle long to the pole direction. */
typedef struct meridian {
    double d0[3], pole[3], offset0, angle, sign;
} meridian;

static void meridian_start(meridian *m, const float *edge, const double pole[3])
{
    double x = fabs((double)edge[0]), y = edge[1] - HEAD_CENTRE_Y, z = edge[2] - HEAD_CENTRE_Z;
    double r0 = sqrt(x * x + y * y + z * z);
    m->d0[0] = x / r0, m->d0[1] = y / r0, m->d0[2] = z / r0;
    memcpy(m->pole, pole, sizeof m->pole);
    double cosa = m->d0[0] * pole[0] + m->d0[1] * pole[1] + m->d0[2] * pole[2];
    m->angle = acos(cosa < -1.0 ? -1.0 : (cosa > 1.0 ? 1.0 : cosa));
    m->offset0 = r0 - head_radius(m->d0);
    m->sign = edge[0] < 0.0f ? -1.0 : 1.0;
}

/* The meridian's point a share t of the way by angle (x positive): on the head's surface but
 * for the offset, which fades out so that the meridian leaves the skin's edge smoothly. */
static void meridian_point(const meridian *m, double t, double out[3])
{
    double w0 = sin((1.0 - t) * m->angle) / sin(m->angle), w1 = sin(t * m->angle) / sin(m->angle);
    double dir[3];
    for (int c = 0; c < 3; c++)
        dir[c] = w0 * m->d0[c] + w1 * m->pole[c];
    double r = head_radius(dir) + m->offset0 * (1.0 - smooth01(t / HEAD_FADE));
    out[0] = r * dir[0];
    out[1] = HEAD_CENTRE_Y + r * dir[1];
    out[2] = HEAD_CENTRE_Z + r * dir[2];
}

/* Adds the back of the head: from each boundary vertex of the skin a meridian of directions
 * turns along the great circle toward the pole direction; its points lie on the head's surface,
 * but for the first ones, which leave the skin's edge smoothly. The rings step along each
 * meridian by its length, closer near the face, so the short turn under the chin gets its
 * share of rings. The jaw weights of the chin and jaw fade out over the first rings. */
static void add_head_back(builder *b, const detail *d, const uint32_t *loop, int n)
{
    const int rings = d->head_rings;
    const double pole_dir[3] = {0.0, sin(HEAD_POLE_UP), -cos(HEAD_POLE_UP)};
    uint32_t first = b->vertex_count;
    /* The vertices ring by ring, placed below meridian by meridian. */
    for (int k = 1; k <= rings; k++)
        for (int i = 0; i < n; i++) {
            const float *p = b->xyz + 3 * loop[i];
            uint32_t v =
                add_vertex(b, p[0], p[1], p[2], b->uv[2 * loop[i]], b->uv[2 * loop[i] + 1]);
            add_member(b, G_HEAD_BACK, v, 1.0);
            double jaw =
                jaw_weight(fabs((double)p[0]), p[1]) * (1.0 - smooth01(k / HEAD_JAW_RINGS));
            add_member(b, G_JAW_BONE, v, jaw);
        }
    /* Where each ring crosses each meridian, by angle: its share of the meridian's length, kept
     * for now in the vertex's x. */
    for (int i = 0; i < n; i++) {
        meridian m;
        meridian_start(&m, b->xyz + 3 * loop[i], pole_dir);
        /* The meridian's length at MERIDIAN_SAMPLES even steps of angle. */
        double length[MERIDIAN_SAMPLES + 1], prev[3] = {m.d0[0], m.d0[1], m.d0[2]};
        meridian_point(&m, 0.0, prev);
        length[0] = 0.0;
        for (int j = 1; j <= MERIDIAN_SAMPLES; j++) {
            double q[3];
            meridian_point(&m, (double)j / MERIDIAN_SAMPLES, q);
            length[j] = length[j - 1] + sqrt((q[0] - prev[0]) * (q[0] - prev[0]) +
                                             (q[1] - prev[1]) * (q[1] - prev[1]) +
                                             (q[2] - prev[2]) * (q[2] - prev[2]));
            memcpy(prev, q, sizeof prev);
        }
        int j = 0;
        for (int k = 1; k <= rings; k++) {
            double f = (double)k / (rings + 1);
            double want =
                length[MERIDIAN_SAMPLES] * f * (1.0 - RING_SPREAD * (1.0 - f) * (1.0 - f));
            while (j + 1 < MERIDIAN_SAMPLES && length[j + 1] < want)
                j++;
            double t = (j + (want - length[j]) / (length[j + 1] - length[j])) / MERIDIAN_SAMPLES;
            b->xyz[3 * (first + (uint32_t)((k - 1) * n + i))] = (float)t;
        }
    }
    /* Meridians of quite different lengths meet at the loop's corners: smoothing the shares along
     * each ring keeps the rings from zigzagging there. (a + c) + 2b is the same for the mirror
     * image, so the head stays an exact mirror image of itself. */
    for (int k = 1; k <= rings; k++) {
        float *ring = b->xyz + 3 * (first + (uint32_t)((k - 1) * n));
        for (int pass = 0; pass < RING_SMOOTHING; pass++) {
            for (int i = 0; i < n; i++)
                ring[3 * i + 1] = ring[3 * i];
            for (int i = 0; i < n; i++) {
                float a = ring[3 * ((i + n - 1) % n) + 1], c = ring[3 * ((i + 1) % n) + 1];
                ring[3 * i] = 0.25f * ((a + c) + 2.0f * ring[3 * i + 1]);
            }
        }
        for (int i = 0; i < n; i++) {
            meridian m;
            meridian_start(&m, b->xyz + 3 * loop[i], pole_dir);
            double q[3];
            meridian_point(&m, ring[3 * i], q);
            ring[3 * i + 0] = (float)(m.sign * q[0]);
            ring[3 * i + 1] = (float)q[1];
            ring[3 * i + 2] = (float)q[2];
        }
    }
    double rp = head_radius(pole_dir);
    uint32_t pole = add_vertex(b, 0.0, HEAD_CENTRE_Y + rp * pole_dir[1],
                               HEAD_CENTRE_Z + rp * pole_dir[2], 0.5 * SKIN_UV_WIDTH, 1.0);
    add_member(b, G_HEAD_BACK, pole, 1.0);
    for (int k = 0; k <= rings; k++)
        for (int i = 0; i < n; i++) {
            int i1 = (i + 1) % n;
            /* ring 0 is the skin's own boundary */
            uint32_t a = k == 0 ? loop[i] : first + (uint32_t)((k - 1) * n + i);
            uint32_t c = k == 0 ? loop[i1] : first + (uint32_t)((k - 1) * n + i1);
            if (k < rings) {
                uint32_t a1 = first + (uint32_t)(k * n + i), c1 = first + (uint32_t)(k * n + i1);
                const uint32_t quad[4] = {a, a1, c1, c};
                add_polygon(b, 4, quad, 0);
            } else {
                const uint32_t fan[3] = {a, pole, c};
                add_polygon(b, 3, fan, 0);
            }
        }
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
    add_member(b, G_JAW_BONE, v, jaw);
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
        b->landmark[L_EYE_CENTRE + side] = add_eyeball(b, g, d, sign, G_EYEBALL + side);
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
    /* The parts behind the skin, after the eyeballs. */
    b->landmark[L_TEETH_UPPER_MID] = add_teeth(b, d, 0);
    b->landmark[L_TEETH_LOWER_MID] = add_teeth(b, d, 1);
    b->landmark[L_TONGUE_TIP] = add_tongue(b, d);
    add_cavity(b, d);
    add_head_back(b, d, b->loop, boundary_loop(g, upper, b->loop));
    add_socket(b, g, d, 1.0);
    add_socket(b, g, d, -1.0);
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
    size_t loop = 2 * (size_t)(g->rows + g->cols);
    size_t eye_rings = 4 + (size_t)d->eyeball_back_rings;
    size_t eyeball = 2 + eye_rings * (size_t)d->eyeball_segments;
    size_t teeth = 4 * (2 * (size_t)d->teeth_stations + 1);
    size_t tongue = 2 * (2 * (size_t)d->tongue_cols + 1) * ((size_t)d->tongue_rows + 1);
    size_t cavity = 1 + (size_t)d->cavity_rings * (size_t)d->cavity_segments;
    size_t head = 1 + (size_t)d->head_rings * loop + 4 * (size_t)d->eyeball_segments;
    size_t vertices = 2 * grid + 2 * eyeball + 2 * teeth + tongue + cavity + head;
    size_t polygons = grid + 2 * (eye_rings + 1) * (size_t)d->eyeball_segments + 2 * teeth +
                      tongue + cavity + ((size_t)d->head_rings + 1) * loop;
    FM_LAYOUT_TAKE(l, b->xyz, 3 * vertices);
    FM_LAYOUT_TAKE(l, b->uv, 2 * vertices);
    FM_LAYOUT_TAKE(l, b->corner_uvs, 2 * 4 * polygons);
    FM_LAYOUT_TAKE(l, b->upper, grid);
    FM_LAYOUT_TAKE(l, b->lower, grid);
    FM_LAYOUT_TAKE(l, b->loop, loop);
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
