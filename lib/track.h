/* The track's private layout, shared with the track file readers. */
#ifndef FM_TRACK_H
#define FM_TRACK_H

#include "alloc.h"

/* Most phonemes and keys one track may hold. */
#define FM__TRACK_MAX (1u << 24)

typedef struct fm__segment {
    double start, end;
    uint32_t phoneme;
    float weight;
} fm__segment;

typedef struct fm__key {
    double time;
    uint32_t expression;
    float weight;
} fm__key;

struct fm_track {
    fm_allocator allocator;
    const fm_phonemes *phonemes;
    const fm_expressions *expressions;
    uint32_t count, capacity; /* segments, in time order */
    fm__segment *segments;
    uint32_t key_count, key_capacity; /* keys, sorted by expression, then time */
    fm__key *keys;
};

/* Drops the phonemes appended after the first `count`: how a reader undoes a failed file. */
void fm__track_truncate(fm_track *track, uint32_t count);

#endif
