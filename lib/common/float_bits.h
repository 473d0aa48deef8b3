/* A float's bits, for comparing values exactly: 0 and -0 differ, as do two NaNs' payloads. */
#ifndef FM_FLOAT_BITS_H
#define FM_FLOAT_BITS_H

#include <stdint.h>
#include <string.h>

static inline uint32_t fm__float_bits(float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    return u;
}

#endif
