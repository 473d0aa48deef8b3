/* Anti-aliased wire-frame drawing into an 8-bit indexed raster; see canvas.h. */
#include "canvas.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Clip margin in pixels: enough that nothing dropped by clipping could have touched the canvas
 * (a line touches the two pixels nearest its centre line, and end pixels half a pixel beyond). */
#define CLIP_MARGIN 2.0

/* Sub-samples per axis for the pixels on a disc's rim. */
#define DOT_SAMPLES 8

int canvas_init(canvas *c, int width, int height)
{
    if (!c)
        return -1;
    c->width = c->height = 0;
    c->pixels = NULL;
    if (width < 1 || width > CANVAS_MAX_SIZE || height < 1 || height > CANVAS_MAX_SIZE)
        return -1;
    c->pixels = calloc((size_t)width * (size_t)height, 1);
    if (!c->pixels)
        return -1;
    c->width = width;
    c->height = height;
    return 0;
}

void canvas_free(canvas *c)
{
    if (!c)
        return;
    free(c->pixels);
    c->pixels = NULL;
    c->width = c->height = 0;
}

/* A canvas the drawing functions may touch: pixels present and a size canvas_init accepts. */
static int canvas_ok(const canvas *c)
{
    return c && c->pixels && c->width >= 1 && c->width <= CANVAS_MAX_SIZE && c->height >= 1 &&
           c->height <= CANVAS_MAX_SIZE;
}

void canvas_clear(canvas *c)
{
    if (canvas_ok(c))
        memset(c->pixels, 0, (size_t)c->width * (size_t)c->height);
}

static double to_linear(int v) { return pow(v / 255.0, 2.2); }

void canvas_palette(unsigned char rgb[256 * 3])
{
    static const unsigned char background[3] = {20, 22, 30};
    static const unsigned char inks[CANVAS_INKS][3] = {
        {232, 234, 240}, /* white */
        {255, 150, 40},  /* orange */
        {70, 210, 235},  /* cyan */
        {240, 95, 95},   /* soft red */
    };
    if (!rgb)
        return;
    for (int i = 0; i < 256; i++)
        memcpy(rgb + 3 * i, background, 3);
    for (int ink = 0; ink < CANVAS_INKS; ink++)
        for (int level = 1; level <= CANVAS_LEVELS; level++) {
            double t = (double)level / CANVAS_LEVELS;
            unsigned char *out = rgb + 3 * (1 + ink * CANVAS_LEVELS + level - 1);
            for (int k = 0; k < 3; k++) {
                double lin = to_linear(background[k]) * (1.0 - t) + to_linear(inks[ink][k]) * t;
                out[k] = (unsigned char)(pow(lin, 1.0 / 2.2) * 255.0 + 0.5);
            }
        }
}

/* Coverage level (0..CANVAS_LEVELS) of a palette index; the spare indices count as empty. */
static int level_of(unsigned char index)
{
    if (index == 0 || index > CANVAS_INKS * CANVAS_LEVELS)
        return 0;
    return (index - 1) % CANVAS_LEVELS + 1;
}

/* Puts coverage (0..1) of ink at pixel (x, y) unless the pixel already has at least as much. */
static void plot(canvas *c, int x, int y, double coverage, int ink)
{
    if (x < 0 || y < 0 || x >= c->width || y >= c->height || !(coverage > 0.0))
        return;
    int level = coverage >= 1.0 ? CANVAS_LEVELS : (int)(coverage * CANVAS_LEVELS + 0.5);
    if (level == 0)
        return;
    unsigned char *p = c->pixels + (size_t)y * (size_t)c->width + (size_t)x;
    if (level > level_of(*p))
        *p = (unsigned char)(1 + ink * CANVAS_LEVELS + level - 1);
}

/* A segment being clipped (Liang-Barsky): the parameter range [t0, t1] still inside, and which
 * box edge (0..3: left, right, top, bottom; -1 for none) cut each end. */
typedef struct clip {
    double t0, t1;
    int edge0, edge1;
} clip;

/* Narrows the range to where p * t <= q, the inside of edge. Returns 0 when nothing is left. */
static int clip_edge(clip *s, double p, double q, int edge)
{
    if (p == 0.0)
        return q >= 0.0;
    double t = q / p;
    if (p < 0.0) {
        if (t > s->t1)
            return 0;
        if (t > s->t0)
            s->t0 = t, s->edge0 = edge;
    } else {
        if (t < s->t0)
            return 0;
        if (t < s->t1)
            s->t1 = t, s->edge1 = edge;
    }
    return 1;
}

/* The point at t on a..b, put exactly on the edge that cut it and clamped into the box: far-off
 * ends lose precision, and the drawing loops rely on bounded coordinates. */
static void clip_point(const double a[2], const double b[2], double t, int edge,
                       const double box[4], double out[2])
{
    for (int k = 0; k < 2; k++) {
        /* From the nearer end, so a short piece of a long segment keeps its precision. */
        double v = t < 0.5 ? a[k] + t * (b[k] - a[k]) : b[k] - (1.0 - t) * (b[k] - a[k]);
        if (edge >= 0 && edge / 2 == k)
            v = box[edge];
        out[k] = v < box[2 * k] ? box[2 * k] : v > box[2 * k + 1] ? box[2 * k + 1] : v;
    }
}

/* Wu-style pass along the major axis u (minor axis v), u0 <= u1, in pixel-centre coordinates
 * (pixel k's centre at k). Each cell along u gets the length of the segment inside it, split
 * between the two cells nearest the line across it. */
static void wu_pass(canvas *c, double u0, double v0, double u1, double v1, int steep, int ink)
{
    double slope = (v1 - v0) / (u1 - u0);
    int k0 = (int)floor(u0 + 0.5), k1 = (int)floor(u1 + 0.5);
    for (int k = k0; k <= k1; k++) {
        double lo = u0 > k - 0.5 ? u0 : k - 0.5, hi = u1 < k + 0.5 ? u1 : k + 0.5;
        double weight = hi - lo;
        if (!(weight > 0.0))
            continue;
        double v = v0 + (0.5 * (lo + hi) - u0) * slope; /* at the middle of the covered part */
        double vf = floor(v), frac = v - vf;
        int j = (int)vf;
        if (steep) {
            plot(c, j, k, weight * (1.0 - frac), ink);
            plot(c, j + 1, k, weight * frac, ink);
        } else {
            plot(c, k, j, weight * (1.0 - frac), ink);
            plot(c, k, j + 1, weight * frac, ink);
        }
    }
}

void canvas_line(canvas *c, float x0, float y0, float x1, float y1, int ink)
{
    if (!canvas_ok(c) || ink < 0 || ink >= CANVAS_INKS)
        return;
    if (!isfinite(x0) || !isfinite(y0) || !isfinite(x1) || !isfinite(y1))
        return;
    /* Shift so pixel centres sit on integers, in double so the differences cannot overflow. */
    double a[2] = {(double)x0 - 0.5, (double)y0 - 0.5}, b[2] = {(double)x1 - 0.5, (double)y1 - 0.5};
    double dx = b[0] - a[0], dy = b[1] - a[1], p[2], q[2];
    double box[4] = {-CLIP_MARGIN, c->width - 1 + CLIP_MARGIN, -CLIP_MARGIN,
                     c->height - 1 + CLIP_MARGIN};
    clip s = {0.0, 1.0, -1, -1};
    if (!clip_edge(&s, -dx, a[0] - box[0], 0) || !clip_edge(&s, dx, box[1] - a[0], 1) ||
        !clip_edge(&s, -dy, a[1] - box[2], 2) || !clip_edge(&s, dy, box[3] - a[1], 3) ||
        s.t0 > s.t1)
        return; /* t0 == t1 may still be a long piece of a huge line: the ends decide below */
    clip_point(a, b, s.t0, s.edge0, box, p);
    clip_point(a, b, s.t1, s.edge1, box, q);
    if (fabs(q[0] - p[0]) >= fabs(q[1] - p[1])) {
        if (q[0] == p[0])
            return; /* a point: no length, no ink */
        if (p[0] < q[0])
            wu_pass(c, p[0], p[1], q[0], q[1], 0, ink);
        else
            wu_pass(c, q[0], q[1], p[0], p[1], 0, ink);
    } else {
        if (p[1] < q[1])
            wu_pass(c, p[1], p[0], q[1], q[0], 1, ink);
        else
            wu_pass(c, q[1], q[0], p[1], p[0], 1, ink);
    }
}

/* Fraction of pixel (i, j) inside the disc: exact inside and outside the rim, sampled on it. */
static double disc_coverage(int i, int j, double x, double y, double r)
{
    double dx = i + 0.5 - x, dy = j + 0.5 - y, d = sqrt(dx * dx + dy * dy);
    if (d <= r - 0.7072) /* half the pixel diagonal: the whole pixel is inside */
        return 1.0;
    if (d >= r + 0.7072)
        return 0.0;
    int inside = 0;
    for (int sy = 0; sy < DOT_SAMPLES; sy++)
        for (int sx = 0; sx < DOT_SAMPLES; sx++) {
            double px = i + (sx + 0.5) / DOT_SAMPLES - x, py = j + (sy + 0.5) / DOT_SAMPLES - y;
            inside += px * px + py * py < r * r;
        }
    return (double)inside / (DOT_SAMPLES * DOT_SAMPLES);
}

void canvas_dot(canvas *c, float x, float y, float radius, int ink)
{
    if (!canvas_ok(c) || ink < 0 || ink >= CANVAS_INKS)
        return;
    if (!isfinite(x) || !isfinite(y) || !isfinite(radius) || !(radius > 0.0f))
        return;
    /* Bounding box clamped to the canvas in double before any conversion to int. */
    double left = floor((double)x - radius - 1.0), right = ceil((double)x + radius + 1.0);
    double top = floor((double)y - radius - 1.0), bottom = ceil((double)y + radius + 1.0);
    if (right < 0.0 || bottom < 0.0 || left > c->width - 1 || top > c->height - 1)
        return;
    int i0 = left < 0.0 ? 0 : (int)left, j0 = top < 0.0 ? 0 : (int)top;
    int i1 = right > c->width - 1 ? c->width - 1 : (int)right;
    int j1 = bottom > c->height - 1 ? c->height - 1 : (int)bottom;
    for (int j = j0; j <= j1; j++)
        for (int i = i0; i <= i1; i++)
            plot(c, i, j, disc_coverage(i, j, x, y, radius), ink);
}
