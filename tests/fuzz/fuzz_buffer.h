/* A growing buffer the fuzzers write into (an fm_write_fn), to read back what they wrote. */
#ifndef FUZZ_BUFFER_H
#define FUZZ_BUFFER_H

#include <facemuscle/facemuscle.h>

#include <stdlib.h>
#include <string.h>

typedef struct buffer {
    char *data; /* free() it */
    size_t size, cap;
} buffer;

static int32_t append(void *user, const void *data, size_t size)
{
    buffer *b = user;
    if (b->size + size > b->cap) {
        size_t cap = (b->size + size) * 2;
        char *grown = realloc(b->data, cap);
        if (!grown)
            return 1;
        b->data = grown;
        b->cap = cap;
    }
    memcpy(b->data + b->size, data, size);
    b->size += size;
    return 0;
}

#endif
