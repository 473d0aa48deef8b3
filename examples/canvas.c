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

/* Liang-Barsky step: narrows [*t0, *t1] to where p * t <= q. Returns 0 when nothing is left. */
static int clip_edge(double p, double q, double *t0, double *t1)
{
    if (p == 0.0)
        return q >= 0.0;
    double t = q / p;
    if (p < 0.0) {
        if (t > *t1)
            return 0;
        if (t > *t0)
            *t0 = t;
    } else {
        if (t < *t0)
            return 0;
        if (t < *t1)
            *t1 = t;
    }
    return 1;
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
    double ax = (double)x0 - 0.5, ay = (double)y0 - 0.5, bx = (double)x1 - 0.5,
           by = (double)y1 - 0.5;
    double dx = bx - ax, dy = by - ay, t0 = 0.0, t1 = 1.0;
    double xmin = -CLIP_MARGIN, ymin = -CLIP_MARGIN;
    double xmax = c->width - 1 + CLIP_MARGIN, ymax = c->height - 1 + CLIP_MARGIN;
    if (!clip_edge(-dx, ax - xmin, &t0, &t1) || !clip_edge(dx, xmax - ax, &t0, &t1) ||
        !clip_edge(-dy, ay - ymin, &t0, &t1) || !clip_edge(dy, ymax - ay, &t0, &t1))
        return;
    if (!(t0 < t1))
        return;
    double cx0 = ax + t0 * dx, cy0 = ay + t0 * dy, cx1 = ax + t1 * dx, cy1 = ay + t1 * dy;
    /* Rounding can put a clipped end a hair outside the box; the loops below rely on bounds. */
    if (!(fabs(cx0) < 1e6 && fabs(cy0) < 1e6 && fabs(cx1) < 1e6 && fabs(cy1) < 1e6))
        return;
    if (fabs(cx1 - cx0) >= fabs(cy1 - cy0)) {
        if (cx1 == cx0)
            return; /* a point: no length, no ink */
        if (cx0 < cx1)
            wu_pass(c, cx0, cy0, cx1, cy1, 0, ink);
        else
            wu_pass(c, cx1, cy1, cx0, cy0, 0, ink);
    } else {
        if (cy0 < cy1)
            wu_pass(c, cy0, cx0, cy1, cx1, 1, ink);
        else
            wu_pass(c, cy1, cx1, cy0, cx0, 1, ink);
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
