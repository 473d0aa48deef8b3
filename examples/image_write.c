/* PNG and animated GIF writers for indexed canvases; see image_write.h. Plain C99: no zlib. */
#include "image_write.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- Files: write to "<path>.tmp", rename over path only when complete ---- */

static char *copy_string(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    char *t = malloc(n + m + 1);
    if (t) {
        memcpy(t, s, n);
        memcpy(t + n, suffix, m + 1);
    }
    return t;
}

/* Closes f, then renames temp over path if ok or removes temp. Returns 0 or -1. */
static int finish_file(FILE *f, const char *temp, const char *path, int ok)
{
    if (ferror(f))
        ok = 0;
    if (fclose(f) != 0) /* flushes: a full disk shows up here */
        ok = 0;
    if (ok && rename(temp, path) != 0)
        ok = 0;
    if (!ok)
        remove(temp);
    return ok ? 0 : -1;
}

static void put_be32(unsigned char *p, uint32_t v)
{
    p[0] = (unsigned char)(v >> 24);
    p[1] = (unsigned char)(v >> 16);
    p[2] = (unsigned char)(v >> 8);
    p[3] = (unsigned char)v;
}

/* ---- A growing byte buffer that remembers running out of memory ---- */

typedef struct buffer {
    unsigned char *data;
    size_t size, capacity;
    int failed;
} buffer;

static void buffer_byte(buffer *b, unsigned char v)
{
    if (b->size == b->capacity) {
        size_t capacity = b->capacity ? b->capacity * 2 : 4096;
        unsigned char *data = capacity > b->capacity ? realloc(b->data, capacity) : NULL;
        if (!data) {
            b->failed = 1;
            return;
        }
        b->data = data;
        b->capacity = capacity;
    }
    b->data[b->size++] = v;
}

/* ---- Deflate (RFC 1951): LZ77 over a 32 KiB window, fixed Huffman codes ---- */

#define WINDOW 32768
#define HASH_BITS 15
#define MIN_MATCH 3
#define MAX_MATCH 258
#define MAX_CHAIN 128  /* candidates tried per position: bounds the time on repetitive input */
#define RGB_CHAIN 16   /* fewer for filtered RGB rows: long chains of small values, little gain */
#define LAZY_LENGTH 32 /* matches shorter than this are worth checking one byte later */
#define STORED_MAX 65535

/* Lengths 3..258 (symbols 257..285) and distances 1..32768: base and extra bits. */
static const unsigned short length_base[29] = {3,  4,  5,  6,   7,   8,   9,   10,  11, 13,
                                               15, 17, 19, 23,  27,  31,  35,  43,  51, 59,
                                               67, 83, 99, 115, 131, 163, 195, 227, 258};
static const unsigned char length_extra[29] = {0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2,
                                               2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0};
static const unsigned short distance_base[30] = {
    1,   2,   3,   4,   5,   7,    9,    13,   17,   25,   33,   49,   65,    97,    129,
    193, 257, 385, 513, 769, 1025, 1537, 2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577};
static const unsigned char distance_extra[30] = {0, 0, 0,  0,  1,  1,  2,  2,  3,  3,
                                                 4, 4, 5,  5,  6,  6,  7,  7,  8,  8,
                                                 9, 9, 10, 10, 11, 11, 12, 12, 13, 13};

/* Deflate packs bits from the least significant end of each byte. */
typedef struct bit_writer {
    buffer *out;
    uint32_t bits;
    int count;
} bit_writer;

static void put_bits(bit_writer *w, uint32_t value, int n)
{
    w->bits |= value << w->count;
    w->count += n;
    while (w->count >= 8) {
        buffer_byte(w->out, (unsigned char)w->bits);
        w->bits >>= 8;
        w->count -= 8;
    }
}

static void flush_bits(bit_writer *w)
{
    if (w->count > 0)
        put_bits(w, 0, 8 - w->count);
}

/* Huffman codes go out most significant bit first, so they are reversed into the LSB stream. */
static void put_code(bit_writer *w, uint32_t code, int n)
{
    uint32_t reversed = 0;
    for (int i = 0; i < n; i++)
        reversed |= ((code >> i) & 1u) << (n - 1 - i);
    put_bits(w, reversed, n);
}

/* The fixed literal/length code of RFC 1951 section 3.2.6. */
static void put_symbol(bit_writer *w, int symbol)
{
    if (symbol < 144)
        put_code(w, 0x30u + (uint32_t)symbol, 8);
    else if (symbol < 256)
        put_code(w, 0x190u + (uint32_t)(symbol - 144), 9);
    else if (symbol < 280)
        put_code(w, (uint32_t)(symbol - 256), 7);
    else
        put_code(w, 0xC0u + (uint32_t)(symbol - 280), 8);
}

static void put_match(bit_writer *w, size_t length, size_t distance)
{
    int l = 28, d = 29;
    while (length_base[l] > length)
        l--;
    put_symbol(w, 257 + l);
    put_bits(w, (uint32_t)(length - length_base[l]), length_extra[l]);
    while (distance_base[d] > distance)
        d--;
    put_code(w, (uint32_t)d, 5); /* fixed distance codes are all 5 bits */
    put_bits(w, (uint32_t)(distance - distance_base[d]), distance_extra[d]);
}

/* Hash chains: head[h] and prev[position % WINDOW] hold position + 1, 0 for none. */
typedef struct matcher {
    const unsigned char *data;
    size_t size;
    uint32_t *head, *prev;
} matcher;

static uint32_t hash3(const unsigned char *p)
{
    uint32_t v = (uint32_t)p[0] << 16 | (uint32_t)p[1] << 8 | p[2];
    return (uint32_t)(v * 2654435761u) >> (32 - HASH_BITS);
}

static void insert(matcher *m, size_t pos)
{
    if (pos + MIN_MATCH > m->size)
        return;
    uint32_t h = hash3(m->data + pos);
    m->prev[pos % WINDOW] = m->head[h];
    m->head[h] = (uint32_t)(pos + 1);
}

/* Longest earlier match for the bytes at pos (0 if shorter than MIN_MATCH); sets *distance. */
static size_t longest_match(const matcher *m, size_t pos, size_t *distance, int max_chain)
{
    size_t limit = m->size - pos, best = 0;
    if (limit > MAX_MATCH)
        limit = MAX_MATCH;
    if (limit < MIN_MATCH)
        return 0;
    const unsigned char *a = m->data + pos;
    uint32_t candidate = m->head[hash3(a)];
    for (int chain = 0; candidate && chain < max_chain; chain++) {
        size_t q = candidate - 1;
        if (q >= pos || pos - q > WINDOW)
            break;
        const unsigned char *b = m->data + q;
        if (b[best] == a[best]) { /* cheap test: only a longer match is of use */
            size_t len = 0;
            while (len < limit && a[len] == b[len])
                len++;
            if (len > best) {
                best = len;
                *distance = pos - q;
                if (best == limit)
                    break;
            }
        }
        uint32_t next = m->prev[q % WINDOW];
        if (next >= candidate) /* the slot was reused by a newer position: chain ends */
            break;
        candidate = next;
    }
    return best >= MIN_MATCH ? best : 0;
}

/* One final block with the fixed codes. Returns 0, or -1 out of memory. */
static int deflate_fixed(const unsigned char *data, size_t size, buffer *out, int max_chain)
{
    matcher m = {data, size, calloc((size_t)1 << HASH_BITS, sizeof(uint32_t)),
                 calloc(WINDOW, sizeof(uint32_t))};
    if (!m.head || !m.prev) {
        free(m.head);
        free(m.prev);
        return -1;
    }
    bit_writer w = {out, 0, 0};
    put_bits(&w, 1, 1); /* BFINAL */
    put_bits(&w, 1, 2); /* BTYPE 01: fixed Huffman */
    size_t pos = 0;
    while (pos < size && !out->failed) {
        size_t distance = 0, length = longest_match(&m, pos, &distance, max_chain);
        insert(&m, pos);
        if (length && length < LAZY_LENGTH && pos + 1 < size) {
            size_t distance2 = 0, length2 = longest_match(&m, pos + 1, &distance2, max_chain);
            if (length2 > length) { /* a literal now buys a longer match next */
                put_symbol(&w, data[pos]);
                pos++;
                continue;
            }
        }
        if (length) {
            put_match(&w, length, distance);
            for (size_t k = 1; k < length; k++)
                insert(&m, pos + k);
            pos += length;
        } else {
            put_symbol(&w, data[pos]);
            pos++;
        }
    }
    put_symbol(&w, 256); /* end of block */
    flush_bits(&w);
    free(m.head);
    free(m.prev);
    return out->failed ? -1 : 0;
}

/* Stored blocks, for data the fixed codes would expand. */
static void deflate_stored(const unsigned char *data, size_t size, buffer *out)
{
    size_t pos = 0;
    do {
        size_t n = size - pos > STORED_MAX ? STORED_MAX : size - pos;
        buffer_byte(out, pos + n == size); /* BFINAL, BTYPE 00, padding to the byte */
        buffer_byte(out, (unsigned char)n);
        buffer_byte(out, (unsigned char)(n >> 8));
        buffer_byte(out, (unsigned char)~n);
        buffer_byte(out, (unsigned char)(~n >> 8));
        for (size_t k = 0; k < n; k++)
            buffer_byte(out, data[pos + k]);
        pos += n;
    } while (pos < size && !out->failed);
}

static uint32_t adler32(const unsigned char *p, size_t n)
{
    uint32_t a = 1, b = 0;
    while (n > 0) {
        size_t k = n < 5552 ? n : 5552; /* the most bytes before b can overflow 32 bits */
        n -= k;
        while (k--) {
            a += *p++;
            b += a;
        }
        a %= 65521;
        b %= 65521;
    }
    return b << 16 | a;
}

/* A zlib stream (RFC 1950) of data. Returns 0, or -1 out of memory. */
static int zlib_compress(const unsigned char *data, size_t size, buffer *out, int max_chain)
{
    buffer_byte(out, 0x78); /* deflate, 32 KiB window */
    buffer_byte(out, 0x5E); /* check bits for 0x78, "fast" level */
    if (deflate_fixed(data, size, out, max_chain) != 0)
        return -1;
    size_t stored = size + 5 * (size / STORED_MAX + 1);
    if (out->size - 2 > stored) {
        out->size = 2;
        deflate_stored(data, size, out);
    }
    unsigned char check[4];
    put_be32(check, adler32(data, size));
    for (int i = 0; i < 4; i++)
        buffer_byte(out, check[i]);
    return out->failed ? -1 : 0;
}

/* ---- PNG ---- */

#define IDAT_MAX 65536

static void crc_table_init(uint32_t table[256])
{
    for (uint32_t n = 0; n < 256; n++) {
        uint32_t c = n;
        for (int k = 0; k < 8; k++)
            c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
        table[n] = c;
    }
}

static uint32_t crc_update(const uint32_t table[256], uint32_t crc, const unsigned char *p,
                           size_t n)
{
    while (n--)
        crc = table[(crc ^ *p++) & 0xFF] ^ (crc >> 8);
    return crc;
}

/* Length, type, data and the CRC of type and data. Returns 0, or -1 on a short write. */
static int write_chunk(FILE *f, const uint32_t table[256], const char *type,
                       const unsigned char *data, size_t size)
{
    unsigned char head[8], tail[4];
    put_be32(head, (uint32_t)size);
    memcpy(head + 4, type, 4);
    uint32_t crc = crc_update(table, 0xFFFFFFFFu, head + 4, 4);
    put_be32(tail, crc_update(table, crc, data, size) ^ 0xFFFFFFFFu);
    if (fwrite(head, 1, 8, f) != 8 || (size && fwrite(data, 1, size, f) != size) ||
        fwrite(tail, 1, 4, f) != 4)
        return -1;
    return 0;
}

/* The whole file: signature, header, the palette for indexed images, data, end. */
static int png_file(FILE *f, int width, int height, int colour_type,
                    const unsigned char palette[768], const buffer *idat)
{
    static const unsigned char signature[8] = {137, 80, 78, 71, 13, 10, 26, 10};
    uint32_t table[256];
    crc_table_init(table);
    unsigned char ihdr[13];
    put_be32(ihdr, (uint32_t)width);
    put_be32(ihdr + 4, (uint32_t)height);
    ihdr[8] = 8;                          /* bit depth */
    ihdr[9] = (unsigned char)colour_type; /* 3: indexed, 2: RGB */
    ihdr[10] = 0;                         /* deflate */
    ihdr[11] = 0;                         /* adaptive filtering */
    ihdr[12] = 0;                         /* no interlace */
    if (fwrite(signature, 1, 8, f) != 8 || write_chunk(f, table, "IHDR", ihdr, 13) != 0 ||
        (palette && write_chunk(f, table, "PLTE", palette, 768) != 0))
        return -1;
    for (size_t pos = 0; pos < idat->size; pos += IDAT_MAX) {
        size_t n = idat->size - pos > IDAT_MAX ? IDAT_MAX : idat->size - pos;
        if (write_chunk(f, table, "IDAT", idat->data + pos, n) != 0)
            return -1;
    }
    return write_chunk(f, table, "IEND", NULL, 0);
}

/* Compresses the filtered rows and writes the file all or nothing. */
static int png_finish(const char *path, int width, int height, int colour_type,
                      const unsigned char palette[768], const unsigned char *raw, size_t size)
{
    buffer idat = {NULL, 0, 0, 0};
    int ok = zlib_compress(raw, size, &idat, colour_type == 2 ? RGB_CHAIN : MAX_CHAIN) == 0;
    char *temp = ok ? copy_string(path, ".tmp") : NULL;
    FILE *f = temp ? fopen(temp, "wb") : NULL;
    int result = -1;
    if (f)
        result = finish_file(f, temp, path,
                             png_file(f, width, height, colour_type, palette, &idat) == 0);
    free(temp);
    free(idat.data);
    return result;
}

static int canvas_valid(const canvas *c)
{
    return c && c->pixels && c->width >= 1 && c->width <= CANVAS_MAX_SIZE && c->height >= 1 &&
           c->height <= CANVAS_MAX_SIZE;
}

int png_write(const char *path, const canvas *c, const unsigned char palette[768])
{
    if (!path || !*path || !canvas_valid(c))
        return -1;
    unsigned char default_palette[768];
    if (!palette) {
        canvas_palette(default_palette);
        palette = default_palette;
    }
    /* Each row gets filter type 0: for palette images the PNG spec advises no filtering. */
    size_t row = (size_t)c->width + 1, size = row * (size_t)c->height;
    unsigned char *raw = malloc(size);
    if (!raw)
        return -1;
    for (int y = 0; y < c->height; y++) {
        raw[(size_t)y * row] = 0;
        memcpy(raw + (size_t)y * row + 1, c->pixels + (size_t)y * (size_t)c->width,
               (size_t)c->width);
    }
    int result = png_finish(path, c->width, c->height, 3, palette, raw, size);
    free(raw);
    return result;
}

static int paeth(int a, int b, int c)
{
    int p = a + b - c, pa = abs(p - a), pb = abs(p - b), pc = abs(p - c);
    return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

/* One row filtered by type (0 none, 1 sub, 2 up, 3 average, 4 Paeth) into out; prior is the
 * row above (zeros for the first). Returns the sum of the outputs as signed bytes' sizes, the
 * usual guess at which filter compresses best. */
static unsigned long filter_row(int type, const unsigned char *row, const unsigned char *prior,
                                size_t n, unsigned char *out)
{
    unsigned long cost = 0;
    for (size_t i = 0; i < n; i++) {
        int a = i >= 3 ? row[i - 3] : 0, b = prior[i], c = i >= 3 ? prior[i - 3] : 0;
        int predicted = type == 1   ? a
                        : type == 2 ? b
                        : type == 3 ? (a + b) / 2
                        : type == 4 ? paeth(a, b, c)
                                    : 0;
        unsigned char v = (unsigned char)(row[i] - predicted);
        out[i] = v;
        cost += v < 128 ? v : 256u - v;
    }
    return cost;
}

int png_write_rgb(const char *path, int width, int height, const unsigned char *rgb)
{
    if (!path || !*path || !rgb || width < 1 || height < 1 || width > CANVAS_MAX_SIZE ||
        height > CANVAS_MAX_SIZE)
        return -1;
    size_t n = (size_t)width * 3, row = n + 1, size = row * (size_t)height;
    unsigned char *raw = malloc(size), *zeros = calloc(n, 1), *trial = malloc(n);
    int result = -1;
    if (raw && zeros && trial) {
        /* Each row by the filter whose output looks smallest (shaded images are smooth). */
        for (int y = 0; y < height; y++) {
            const unsigned char *line = rgb + (size_t)y * n;
            const unsigned char *prior = y > 0 ? line - n : zeros;
            unsigned char *out = raw + (size_t)y * row;
            unsigned long best = (unsigned long)-1;
            for (int type = 0; type < 5; type++) {
                unsigned long cost = filter_row(type, line, prior, n, trial);
                if (cost < best) {
                    best = cost;
                    out[0] = (unsigned char)type;
                    memcpy(out + 1, trial, n);
                }
            }
        }
        result = png_finish(path, width, height, 2, NULL, raw, size);
    }
    free(raw);
    free(zeros);
    free(trial);
    return result;
}

/* ---- GIF89a ---- */

#define LZW_MIN_BITS 8
#define LZW_CLEAR 256
#define LZW_END 257
#define LZW_FIRST 258
/* Codes are at most 12 bits. Like giflib and ffmpeg, start over one entry short of a full
 * table, so a decoder never holds 4096 entries (some widen past 12 bits there). */
#define LZW_TABLE_MAX 4095
#define LZW_HASH_BITS 13
#define LZW_HASH (1 << LZW_HASH_BITS) /* open addressing, at most half full */

struct gif_writer {
    FILE *file;
    char *path, *temp;
    int width, height, frames;
    int failed;             /* an I/O or memory error: the file will not be kept */
    unsigned char *shown;   /* the image after the last frame, width * height */
    unsigned char *scratch; /* the rectangle being encoded */
    buffer encoded[2];      /* its image data: opaque, and with transparency */
    /* LZW string table: keys[] holds prefix << 8 | byte, or -1 for an empty slot. */
    int32_t keys[LZW_HASH];
    uint16_t codes[LZW_HASH];
    buffer *out; /* where the LZW codes go */
    uint32_t bits;
    int bit_count;
    unsigned char block[255]; /* image data goes out in sub-blocks of at most 255 bytes */
    int block_size;
    /* RGB frames (gif_open_rgb): the palette comes from the first frame, so the header waits
     * for it; frames are mapped to it through a lazily filled table of nearest entries. */
    int rgb, loop_forever, header_written;
    unsigned char palette[768];
    uint16_t *nearest;      /* RGB_CELLS entries, RGB_UNKNOWN until looked up */
    unsigned char *indexed; /* the RGB frame as indices, width * height */
};

static void gif_bytes(gif_writer *g, const void *data, size_t n)
{
    if (!g->failed && fwrite(data, 1, n, g->file) != n)
        g->failed = 1;
}

static void gif_le16(gif_writer *g, unsigned v)
{
    unsigned char b[2] = {(unsigned char)v, (unsigned char)(v >> 8)};
    gif_bytes(g, b, 2);
}

static void flush_block(gif_writer *g)
{
    if (g->block_size == 0)
        return;
    buffer_byte(g->out, (unsigned char)g->block_size);
    for (int i = 0; i < g->block_size; i++)
        buffer_byte(g->out, g->block[i]);
    g->block_size = 0;
}

/* GIF packs codes from the least significant bit, like deflate. */
static void put_lzw(gif_writer *g, unsigned code, int width)
{
    g->bits |= (uint32_t)code << g->bit_count;
    g->bit_count += width;
    while (g->bit_count >= 8) {
        g->block[g->block_size++] = (unsigned char)g->bits;
        g->bits >>= 8;
        g->bit_count -= 8;
        if (g->block_size == 255)
            flush_block(g);
    }
}

static void lzw_reset(gif_writer *g)
{
    for (int i = 0; i < LZW_HASH; i++)
        g->keys[i] = -1;
}

/* The image data of n >= 1 pixels into out: minimum code size, LZW codes in sub-blocks and the
 * terminator. Returns 0, or -1 out of memory. */
static int lzw_encode(gif_writer *g, const unsigned char *data, size_t n, buffer *out)
{
    out->size = 0;
    g->out = out;
    buffer_byte(out, LZW_MIN_BITS);
    g->bits = 0;
    g->bit_count = 0;
    g->block_size = 0;
    lzw_reset(g);
    int width = LZW_MIN_BITS + 1;
    unsigned next = LZW_FIRST, prefix = data[0];
    put_lzw(g, LZW_CLEAR, width);
    for (size_t i = 1; i < n; i++) {
        int32_t key = (int32_t)(prefix << 8 | data[i]);
        uint32_t slot = (uint32_t)((uint32_t)key * 2654435761u) >> (32 - LZW_HASH_BITS);
        while (g->keys[slot] != -1 && g->keys[slot] != key)
            slot = (slot + 1) & (LZW_HASH - 1);
        if (g->keys[slot] == key) {
            prefix = g->codes[slot];
            continue;
        }
        put_lzw(g, prefix, width);
        if (next < LZW_TABLE_MAX) {
            g->keys[slot] = key;
            g->codes[slot] = (uint16_t)next;
            /* The decoder adds each entry one code later and widens when it holds 2^width
             * entries: for both of us, the code after this one is the first wider one. */
            if (next == 1u << width && width < 12)
                width++;
            next++;
        } else { /* table full: start over */
            put_lzw(g, LZW_CLEAR, width);
            lzw_reset(g);
            width = LZW_MIN_BITS + 1;
            next = LZW_FIRST;
        }
        prefix = data[i];
    }
    put_lzw(g, prefix, width);
    /* The decoder adds an entry on reading that last code, which may widen the end code. */
    if (next == 1u << width && width < 12)
        width++;
    put_lzw(g, LZW_END, width);
    if (g->bit_count > 0)
        put_lzw(g, 0, 8 - g->bit_count);
    flush_block(g);
    buffer_byte(out, 0);
    return out->failed ? -1 : 0;
}

static void gif_free(gif_writer *g)
{
    free(g->nearest);
    free(g->indexed);
    free(g->path);
    free(g->temp);
    free(g->shown);
    free(g->scratch);
    free(g->encoded[0].data);
    free(g->encoded[1].data);
    free(g);
}

/* The writer with its buffers and its temporary file open; nothing written yet. */
static gif_writer *gif_start(const char *path, int width, int height)
{
    if (!path || !*path || width < 1 || width > CANVAS_MAX_SIZE || height < 1 ||
        height > CANVAS_MAX_SIZE)
        return NULL;
    gif_writer *g = calloc(1, sizeof *g);
    if (!g)
        return NULL;
    size_t pixels = (size_t)width * (size_t)height;
    g->width = width;
    g->height = height;
    g->path = copy_string(path, "");
    g->temp = copy_string(path, ".tmp");
    g->shown = malloc(pixels);
    g->scratch = malloc(pixels);
    if (!g->path || !g->temp || !g->shown || !g->scratch || !(g->file = fopen(g->temp, "wb"))) {
        gif_free(g);
        return NULL;
    }
    return g;
}

/* Header, logical screen with a 256-entry global colour table (flags 0xF7), background 0, and
 * the looping extension. Returns 0, or -1 on an I/O error. */
static int gif_header(gif_writer *g, const unsigned char palette[768], int loop_forever)
{
    unsigned char screen[3] = {0xF7, 0, 0};
    gif_bytes(g, "GIF89a", 6);
    gif_le16(g, (unsigned)g->width);
    gif_le16(g, (unsigned)g->height);
    gif_bytes(g, screen, 3);
    gif_bytes(g, palette, 768);
    if (loop_forever) { /* application extension: loop count 0 = forever */
        static const unsigned char netscape[19] = {
            0x21, 0xFF, 11, 'N', 'E', 'T', 'S', 'C', 'A', 'P', 'E', '2', '.', '0', 3, 1, 0, 0, 0};
        gif_bytes(g, netscape, sizeof netscape);
    }
    g->header_written = 1;
    return g->failed ? -1 : 0;
}

gif_writer *gif_open(const char *path, int width, int height, const unsigned char palette[768],
                     int loop_forever)
{
    unsigned char default_palette[768];
    if (!palette) {
        canvas_palette(default_palette);
        palette = default_palette;
    }
    gif_writer *g = gif_start(path, width, height);
    if (g && gif_header(g, palette, loop_forever) != 0) {
        finish_file(g->file, g->temp, g->path, 0);
        gif_free(g);
        return NULL;
    }
    return g;
}

static int add_frame(gif_writer *g, const canvas *c, int delay_centiseconds);

/* ---- RGB frames: a palette by median cut of the first frame, ordered dithering ---- */

#define RGB_CUT_COLOURS 191 /* from the first frame; then a 4 x 4 x 4 cube; 255 stays unused */
#define RGB_CUBE_FIRST 191
#define RGB_SPARE 255
#define RGB_BITS 6 /* the nearest-entry table's resolution per channel */
#define RGB_CELLS (1 << (3 * RGB_BITS))
#define RGB_UNKNOWN 0xFFFFu
#define RGB_DITHER 6.0 /* levels: the dither's full swing, about the palette's spacing on skin */

/* A histogram bin of 5 bits per channel: its pixel count and sums, for the median cut. */
typedef struct colour_bin {
    uint32_t count;
    uint64_t sum[3];
    unsigned char key[3]; /* the bin's 5-bit channels */
} colour_bin;

/* Sorts bins[0, n) by one channel's key (counting sort: keys are 0..31), through temp. */
static void sort_bins(colour_bin *bins, size_t n, int axis, colour_bin *temp)
{
    size_t start[33] = {0};
    for (size_t i = 0; i < n; i++)
        start[bins[i].key[axis] + 1]++;
    for (int k = 0; k < 32; k++)
        start[k + 1] += start[k];
    for (size_t i = 0; i < n; i++)
        temp[start[bins[i].key[axis]]++] = bins[i];
    memcpy(bins, temp, n * sizeof *bins);
}

typedef struct colour_box {
    size_t first, count; /* bins */
    uint64_t pixels;
    int axis, range; /* the longest channel and its extent in bin keys */
} colour_box;

static void measure_box(const colour_bin *bins, colour_box *b)
{
    int lo[3] = {31, 31, 31}, hi[3] = {0, 0, 0};
    b->pixels = 0;
    for (size_t i = b->first; i < b->first + b->count; i++) {
        for (int k = 0; k < 3; k++) {
            lo[k] = bins[i].key[k] < lo[k] ? bins[i].key[k] : lo[k];
            hi[k] = bins[i].key[k] > hi[k] ? bins[i].key[k] : hi[k];
        }
        b->pixels += bins[i].count;
    }
    b->axis = 0;
    for (int k = 1; k < 3; k++)
        if (hi[k] - lo[k] > hi[b->axis] - lo[b->axis])
            b->axis = k;
    b->range = hi[b->axis] - lo[b->axis];
}

/* The palette for an RGB frame: median cut of its colours into RGB_CUT_COLOURS entries (each the
 * mean of its box), then a coarse cube for colours that later frames bring. Returns 0 or -1 out
 * of memory. */
static int build_palette(const unsigned char *rgb, size_t pixels, unsigned char palette[768])
{
    colour_bin *bins = calloc(32768, sizeof *bins), *temp = malloc(32768 * sizeof *temp);
    colour_box boxes[RGB_CUT_COLOURS];
    if (!bins || !temp) {
        free(bins);
        free(temp);
        return -1;
    }
    for (size_t i = 0; i < pixels; i++) {
        const unsigned char *p = rgb + 3 * i;
        colour_bin *b = &bins[(p[0] >> 3) << 10 | (p[1] >> 3) << 5 | (p[2] >> 3)];
        b->count++;
        for (int k = 0; k < 3; k++)
            b->sum[k] += p[k];
    }
    size_t used = 0;
    for (size_t i = 0; i < 32768; i++)
        if (bins[i].count) {
            bins[used] = bins[i];
            bins[used].key[0] = (unsigned char)(i >> 10);
            bins[used].key[1] = (unsigned char)((i >> 5) & 31);
            bins[used].key[2] = (unsigned char)(i & 31);
            used++;
        }
    int box_count = 1;
    boxes[0].first = 0;
    boxes[0].count = used;
    measure_box(bins, &boxes[0]);
    /* Split the box with the most pixels times extent at its pixels' median. */
    while (box_count < RGB_CUT_COLOURS) {
        int best = -1;
        double score = 0.0;
        for (int i = 0; i < box_count; i++) {
            double s = (double)boxes[i].pixels * boxes[i].range;
            if (boxes[i].count > 1 && boxes[i].range > 0 && s > score) {
                score = s;
                best = i;
            }
        }
        if (best < 0)
            break;
        colour_box *b = &boxes[best];
        sort_bins(bins + b->first, b->count, b->axis, temp);
        uint64_t half = b->pixels / 2, seen = 0;
        size_t cut = 0;
        while (cut < b->count - 1 && seen + bins[b->first + cut].count <= half)
            seen += bins[b->first + cut++].count;
        if (cut == 0)
            cut = 1;
        colour_box *n = &boxes[box_count++];
        n->first = b->first + cut;
        n->count = b->count - cut;
        b->count = cut;
        measure_box(bins, b);
        measure_box(bins, n);
    }
    memset(palette, 0, 768);
    for (int i = 0; i < box_count && used > 0; i++) {
        uint64_t sum[3] = {0, 0, 0}, count = 0;
        for (size_t k = boxes[i].first; k < boxes[i].first + boxes[i].count; k++) {
            for (int c = 0; c < 3; c++)
                sum[c] += bins[k].sum[c];
            count += bins[k].count;
        }
        for (int c = 0; c < 3; c++)
            palette[3 * i + c] = (unsigned char)((sum[c] + count / 2) / count);
    }
    /* Unused cut entries repeat the first so that nearest-entry search never lands on black
     * by accident. */
    for (int i = box_count; i < RGB_CUT_COLOURS; i++)
        memcpy(palette + 3 * i, palette, 3);
    for (int i = 0; i < 64; i++) {
        palette[3 * (RGB_CUBE_FIRST + i) + 0] = (unsigned char)(85 * (i >> 4));
        palette[3 * (RGB_CUBE_FIRST + i) + 1] = (unsigned char)(85 * ((i >> 2) & 3));
        palette[3 * (RGB_CUBE_FIRST + i) + 2] = (unsigned char)(85 * (i & 3));
    }
    free(bins);
    free(temp);
    return 0;
}

static unsigned nearest_entry(gif_writer *g, int r, int gr, int b)
{
    unsigned cell = (unsigned)(r >> (8 - RGB_BITS)) << (2 * RGB_BITS) |
                    (unsigned)(gr >> (8 - RGB_BITS)) << RGB_BITS | (unsigned)(b >> (8 - RGB_BITS));
    if (g->nearest[cell] != RGB_UNKNOWN)
        return g->nearest[cell];
    /* The entry nearest the cell's centre. */
    int half = 1 << (7 - RGB_BITS);
    int c[3] = {(r >> (8 - RGB_BITS) << (8 - RGB_BITS)) + half,
                (gr >> (8 - RGB_BITS) << (8 - RGB_BITS)) + half,
                (b >> (8 - RGB_BITS) << (8 - RGB_BITS)) + half};
    long best = -1;
    unsigned index = 0;
    for (unsigned i = 0; i < RGB_SPARE; i++) {
        const unsigned char *p = g->palette + 3 * i;
        long d0 = p[0] - c[0], d1 = p[1] - c[1], d2 = p[2] - c[2];
        long d = 3 * d0 * d0 + 4 * d1 * d1 + 2 * d2 * d2; /* green weighs most to the eye */
        if (best < 0 || d < best) {
            best = d;
            index = i;
        }
    }
    g->nearest[cell] = (uint16_t)index;
    return index;
}

gif_writer *gif_open_rgb(const char *path, int width, int height, int loop_forever)
{
    gif_writer *g = gif_start(path, width, height);
    if (!g)
        return NULL;
    g->rgb = 1;
    g->loop_forever = loop_forever;
    g->nearest = malloc(sizeof *g->nearest * RGB_CELLS);
    g->indexed = malloc((size_t)width * (size_t)height);
    if (!g->nearest || !g->indexed) {
        finish_file(g->file, g->temp, g->path, 0);
        gif_free(g);
        return NULL;
    }
    for (size_t i = 0; i < RGB_CELLS; i++)
        g->nearest[i] = RGB_UNKNOWN;
    return g;
}

int gif_add_frame_rgb(gif_writer *g, const unsigned char *rgb, int delay_centiseconds)
{
    if (!g || g->failed || !g->rgb || !rgb || delay_centiseconds < 0 || delay_centiseconds > 65535)
        return -1;
    size_t pixels = (size_t)g->width * (size_t)g->height;
    if (!g->header_written) {
        if (build_palette(rgb, pixels, g->palette) != 0 ||
            gif_header(g, g->palette, g->loop_forever) != 0) {
            g->failed = 1;
            return -1;
        }
    }
    /* Ordered (4 x 4 Bayer) dithering: the same colour at the same place always maps to the
     * same index, so what did not change stays out of the next frame's rectangle. */
    static const unsigned char bayer[16] = {0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5};
    for (int y = 0; y < g->height; y++)
        for (int x = 0; x < g->width; x++) {
            size_t i = (size_t)y * (size_t)g->width + (size_t)x;
            double offset = RGB_DITHER * ((bayer[(y & 3) * 4 + (x & 3)] + 0.5) / 16.0 - 0.5);
            int c[3];
            for (int k = 0; k < 3; k++) {
                int v = (int)(rgb[3 * i + (size_t)k] + offset + 0.5);
                c[k] = v < 0 ? 0 : v > 255 ? 255 : v;
            }
            g->indexed[i] = (unsigned char)nearest_entry(g, c[0], c[1], c[2]);
        }
    canvas c = {g->width, g->height, g->indexed};
    return add_frame(g, &c, delay_centiseconds);
}

/* Inclusive bounds of the pixels that differ between a and b; returns 0 if none do. */
static int changed_rect(const unsigned char *a, const unsigned char *b, int width, int height,
                        int *x0, int *y0, int *x1, int *y1)
{
    size_t w = (size_t)width;
    int top = 0, bottom = height - 1;
    while (top < height && memcmp(a + (size_t)top * w, b + (size_t)top * w, w) == 0)
        top++;
    if (top == height)
        return 0;
    while (memcmp(a + (size_t)bottom * w, b + (size_t)bottom * w, w) == 0)
        bottom--;
    int left = width - 1, right = 0;
    for (int y = top; y <= bottom; y++) {
        const unsigned char *p = a + (size_t)y * w, *q = b + (size_t)y * w;
        for (int x = 0; x < left; x++)
            if (p[x] != q[x]) {
                left = x;
                break;
            }
        for (int x = width - 1; x > right; x--)
            if (p[x] != q[x]) {
                right = x;
                break;
            }
    }
    *x0 = left;
    *y0 = top;
    *x1 = right;
    *y1 = bottom;
    return 1;
}

int gif_add_frame(gif_writer *g, const canvas *c, int delay_centiseconds)
{
    if (!g || g->rgb)
        return -1;
    return add_frame(g, c, delay_centiseconds);
}

/* Appends an indexed frame (gif_add_frame, and gif_add_frame_rgb once it has mapped its
 * pixels). */
static int add_frame(gif_writer *g, const canvas *c, int delay_centiseconds)
{
    if (!g || g->failed || !c || !c->pixels || c->width != g->width || c->height != g->height ||
        delay_centiseconds < 0 || delay_centiseconds > 65535)
        return -1;
    size_t w = (size_t)g->width;
    const unsigned char *pixels = c->pixels;
    int x0 = 0, y0 = 0, x1 = g->width - 1, y1 = g->height - 1, transparent = -1;
    if (g->frames > 0) {
        /* Only the changed rectangle, drawn over the previous frame (disposal 1). */
        if (!changed_rect(pixels, g->shown, g->width, g->height, &x0, &y0, &x1, &y1))
            x0 = y0 = x1 = y1 = 0; /* nothing changed: one pixel carries the delay */
        /* Unchanged pixels may become an index the rectangle does not use: longer runs. */
        unsigned char used[256] = {0};
        for (int y = y0; y <= y1; y++)
            for (int x = x0; x <= x1; x++)
                used[pixels[(size_t)y * w + (size_t)x]] = 1;
        for (int i = 255; i >= 0 && transparent < 0; i--)
            if (!used[i])
                transparent = i;
    }
    /* With transparency, an unchanged pixel may be sent as itself or as transparent: take
     * whichever continues the run. When much has moved, the extra symbol breaks up more strings
     * than it saves, so the opaque encoding is made too and the smaller one kept. */
    size_t n = 0;
    int last = -1;
    if (transparent >= 0) {
        for (int y = y0; y <= y1; y++)
            for (int x = x0; x <= x1; x++) {
                size_t i = (size_t)y * w + (size_t)x;
                int v = pixels[i];
                if (v == g->shown[i] && v != last)
                    v = transparent;
                g->scratch[n++] = (unsigned char)v;
                last = v;
            }
        if (lzw_encode(g, g->scratch, n, &g->encoded[1]) != 0)
            g->failed = 1;
    }
    n = 0;
    for (int y = y0; y <= y1; y++) {
        memcpy(g->scratch + n, pixels + (size_t)y * w + (size_t)x0, (size_t)(x1 - x0 + 1));
        n += (size_t)(x1 - x0 + 1);
    }
    if (lzw_encode(g, g->scratch, n, &g->encoded[0]) != 0)
        g->failed = 1;
    if (g->failed)
        return -1;
    if (transparent >= 0 && g->encoded[0].size <= g->encoded[1].size)
        transparent = -1;
    const buffer *data = &g->encoded[transparent >= 0];
    /* Graphic control extension: disposal 1 (keep), optional transparency, the delay. */
    unsigned char control[4] = {0x21, 0xF9, 4, (unsigned char)(1 << 2 | (transparent >= 0))};
    unsigned char control_end[2] = {(unsigned char)(transparent >= 0 ? transparent : 0), 0};
    gif_bytes(g, control, 4);
    gif_le16(g, (unsigned)delay_centiseconds);
    gif_bytes(g, control_end, 2);
    unsigned char separator = 0x2C, flags = 0; /* no local colour table, not interlaced */
    gif_bytes(g, &separator, 1);
    gif_le16(g, (unsigned)x0);
    gif_le16(g, (unsigned)y0);
    gif_le16(g, (unsigned)(x1 - x0 + 1));
    gif_le16(g, (unsigned)(y1 - y0 + 1));
    gif_bytes(g, &flags, 1);
    gif_bytes(g, data->data, data->size);
    for (int y = y0; y <= y1; y++)
        memcpy(g->shown + (size_t)y * w + (size_t)x0, pixels + (size_t)y * w + (size_t)x0,
               (size_t)(x1 - x0 + 1));
    g->frames++;
    return g->failed ? -1 : 0;
}

int gif_close(gif_writer *g)
{
    if (!g)
        return -1;
    unsigned char trailer = 0x3B;
    int ok = !g->failed && g->frames > 0;
    if (ok)
        gif_bytes(g, &trailer, 1);
    int result = finish_file(g->file, g->temp, g->path, ok && !g->failed);
    gif_free(g);
    return result;
}
