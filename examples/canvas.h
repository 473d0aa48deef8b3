/* An 8-bit indexed raster for anti-aliased wire-frame drawing, for the examples.
 *
 * Pixels are palette indices: 0 is the background, and each of the CANVAS_INKS inks has a ramp
 * of CANVAS_LEVELS coverage levels from the background to the full ink colour, at index
 * 1 + ink * CANVAS_LEVELS + (level - 1). Indices 253..255 are spare: background colour, and
 * drawing treats them as empty.
 *
 * Coordinates are in pixels, +x right and +y down. Pixel (i, j) is the square
 * [i, i + 1] x [j, j + 1], so its centre is (i + 0.5, j + 0.5) and the whole canvas is
 * [0, width] x [0, height]. A line from (0, 0.5) to (4, 0.5) covers pixels 0..3 of row 0 fully.
 *
 * Drawing keeps the stronger coverage where shapes overlap; on a tie the pixel keeps its ink.
 * Drawing functions accept any float (huge, infinite, NaN): what lies off the canvas is clipped,
 * non-finite input draws nothing, and a bad canvas or ink draws nothing. A line with both ends
 * very far off (beyond ~1e12 pixels) may be drawn slightly off its true place: double precision.
 */
#ifndef CANVAS_H
#define CANVAS_H

#define CANVAS_MAX_SIZE 16384
#define CANVAS_INKS 4
#define CANVAS_LEVELS 63

enum { CANVAS_INK_WHITE, CANVAS_INK_ORANGE, CANVAS_INK_CYAN, CANVAS_INK_RED };

typedef struct canvas {
    int width, height;
    unsigned char *pixels; /* row-major, width * height palette indices */
} canvas;

/* Allocates a width x height canvas cleared to the background. Returns 0, or -1 on a size outside
 * 1..CANVAS_MAX_SIZE or out of memory (then *c is zeroed and needs no canvas_free). */
int canvas_init(canvas *c, int width, int height);

/* Frees the pixels and zeroes *c; safe on a zeroed canvas, NULL, or twice. */
void canvas_free(canvas *c);

/* Sets every pixel to the background. */
void canvas_clear(canvas *c);

/* Fills rgb with the fixed 256-entry palette, 3 bytes (r, g, b) per index. The ramps are blended
 * in linear light so partial coverage looks as bright as it should. */
void canvas_palette(unsigned char rgb[256 * 3]);

/* Anti-aliased line about 1 pixel wide from (x0, y0) to (x1, y1) (Xiaolin Wu style: each column,
 * or row for steep lines, splits its coverage between the two nearest pixels; the end pixels get
 * the fraction of them the segment spans). */
void canvas_line(canvas *c, float x0, float y0, float x1, float y1, int ink);

/* Anti-aliased filled disc of the given radius (in pixels) centred at (x, y). */
void canvas_dot(canvas *c, float x, float y, float radius, int ink);

#endif
