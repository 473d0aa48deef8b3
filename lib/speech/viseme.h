/* The viseme table's private layout, shared with the track (which evaluates it) and the face
 * (which mixes speech in). */
#ifndef FM_VISEME_H
#define FM_VISEME_H

#include "alloc.h"

/* Most action units one viseme may list. */
#define FM__VISEME_UNITS_MAX 256u

struct fm_phonemes {
    fm_allocator allocator;
    size_t block_size;
    const fm_rig *rig;
    /* The speech units: every action unit some viseme uses, in the rig's order. */
    uint32_t unit_count;
    uint32_t *units;       /* rig action unit index of speech unit k */
    uint8_t *articulators; /* fm__articulator of speech unit k */
    float *targets;        /* [viseme * unit_count + k]: viseme's value for speech unit k */
    /* Each viseme as fm_phonemes_get_viseme reports it: its non-zero units in rig order. */
    uint32_t shape_count[FM_VISEME_COUNT];
    const char **shape_names; /* [viseme * unit_count + j] */
    float *shape_values;
    uint32_t muscle_count;
    uint8_t *owned; /* 1 for each muscle a speech unit drives */
};

/* fm_phonemes_create, with messages naming fn, the function the caller called (a face that
 * builds its own visemes passes "fm_face_create"). */
fm_result fm__phonemes_create(const fm_rig *rig, const fm_phonemes_desc *desc, fm_phonemes **out,
                              fm_error *err, const char *fn);

#endif
