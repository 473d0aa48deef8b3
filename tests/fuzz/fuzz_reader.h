/* Decoding fuzz bytes into descriptor fields, for the targets that build objects from fuzzed
 * descriptors. Past the end every read gives 0, so any input decodes. Numbers come mostly from
 * a small grid around the unit a test mesh uses, sometimes from the edges of the float range
 * (NaN, infinity, huge, tiny, negative zero) or from raw bits. */
#ifndef FUZZ_READER_H
#define FUZZ_READER_H

#include <math.h>
#include <stdint.h>
#include <string.h>

typedef struct reader {
    const uint8_t *p;
    size_t n;
} reader;

static inline uint8_t read_byte(reader *r)
{
    if (r->n == 0)
        return 0;
    r->n--;
    return *r->p++;
}

static inline uint32_t read_u32(reader *r)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v = v << 8 | read_byte(r);
    return v;
}

/* A count in [0, limit). */
static inline uint32_t read_count(reader *r, uint32_t limit) { return read_byte(r) % limit; }

static inline float read_float(reader *r)
{
    uint8_t b = read_byte(r);
    if (b < 240)
        return (float)((int)b - 120) / 32.0f; /* [-3.75, 3.72] in steps of 1/32 */
    switch (b) {
    case 240:
        return NAN;
    case 241:
        return INFINITY;
    case 242:
        return -INFINITY;
    case 243:
        return 3.0e38f;
    case 244:
        return -3.0e38f;
    case 245:
        return 1.0e-38f;
    case 246:
        return -0.0f;
    case 247:
        return 1.0e6f;
    case 248:
        return 90.0f;
    case 249:
        return 180.0f;
    default: {
        uint32_t bits = read_u32(r);
        float f;
        memcpy(&f, &bits, sizeof f);
        return f;
    }
    }
}

/* A name: one of a few fixed ones (so that names repeat and refer to each other), NULL, "" or
 * up to 15 bytes of the input. buf holds at least 16 bytes. */
static inline const char *read_name(reader *r, const char *const *pool, uint32_t pool_size,
                                     char *buf)
{
    uint8_t b = read_byte(r);
    if (b < 200)
        return pool[b % pool_size];
    if (b < 210)
        return NULL;
    if (b < 220)
        return "";
    uint32_t n = read_count(r, 16);
    for (uint32_t i = 0; i < n; i++)
        buf[i] = (char)read_byte(r);
    buf[n] = '\0';
    return buf;
}

#endif
