/* Dependency-free image writers for the examples: PNG stills and animated GIFs, of indexed
 * canvases or of RGB pixels.
 *
 * Both write to "<path>.tmp" and rename it over path only once everything was written, so a
 * failure leaves no partial file (and an existing file at path untouched). The palette is 256
 * r, g, b triples; NULL means the canvas palette (canvas_palette). Nothing prints or exits:
 * failure is the return value. */
#ifndef IMAGE_WRITE_H
#define IMAGE_WRITE_H

#include "canvas.h"

/* Writes the canvas as an 8-bit indexed PNG (colour type 3, deflate with LZ77 and the fixed
 * Huffman codes, or stored blocks if that comes out smaller). Returns 0, or -1 on bad arguments,
 * out of memory or an I/O error. */
int png_write(const char *path, const canvas *c, const unsigned char palette[768]);

/* Writes width x height RGB pixels (3 bytes each, row-major) as a truecolour PNG (colour type
 * 2, each row filtered by the filter that looks smallest). Returns 0, or -1 on bad arguments,
 * out of memory or an I/O error. */
int png_write_rgb(const char *path, int width, int height, const unsigned char *rgb);

/* A GIF89a animation written frame by frame. */
typedef struct gif_writer gif_writer;

/* Starts an animation of width x height (1..CANVAS_MAX_SIZE) pixels; loop_forever non-zero adds
 * the NETSCAPE2.0 extension that makes viewers repeat it. Returns NULL on bad arguments, out of
 * memory or an I/O error. */
gif_writer *gif_open(const char *path, int width, int height, const unsigned char palette[768],
                     int loop_forever);

/* Appends the canvas (the animation's size) as a frame shown for delay_centiseconds (0..65535;
 * browsers show delays below 2 as 10). Frames after the first only store the rectangle that
 * changed, over the previous frame, its unchanged pixels transparent if that encodes smaller
 * (each such frame is encoded both ways and the smaller kept). Returns 0, or -1: a bad argument
 * (wrong size, bad delay) changes nothing, while out of memory or an I/O error makes the writer
 * fail from then on. */
int gif_add_frame(gif_writer *g, const canvas *c, int delay_centiseconds);

/* Starts an animation of RGB frames: its palette is made from the first frame (median cut, 191
 * colours, and a coarse cube of 64 for colours that appear later) and each frame is mapped to it
 * with ordered dithering. Returns NULL as gif_open. Takes frames only by gif_add_frame_rgb. */
gif_writer *gif_open_rgb(const char *path, int width, int height, int loop_forever);

/* Appends width x height RGB pixels (the animation's size) as a frame, stored as gif_add_frame
 * stores it. Returns 0, or -1 (bad arguments, or a writer from gif_open) as gif_add_frame. */
int gif_add_frame_rgb(gif_writer *g, const unsigned char *rgb, int delay_centiseconds);

/* Finishes the file and frees the writer. Returns 0 when every frame was written, or -1 (after an
 * earlier error, with no frames, or on an I/O error now; NULL too), leaving no file behind. */
int gif_close(gif_writer *g);

#endif
