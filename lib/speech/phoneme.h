/* The fixed phoneme and viseme sets, and what the coarticulation model needs to know of each
 * phoneme: its articulation class. */
#ifndef FM_PHONEME_H
#define FM_PHONEME_H

#include <stdint.h>

/* How a phoneme is made, which decides how strongly it holds each articulator against its
 * neighbours (coarticulation.c). */
typedef enum fm__phoneme_class {
    FM__CLASS_SILENCE,
    FM__CLASS_BILABIAL,    /* P B M: the lips close */
    FM__CLASS_LABIODENTAL, /* F V: the lower lip meets the upper teeth */
    FM__CLASS_ROUNDED,     /* W R CH JH SH ZH: the lips round or protrude */
    FM__CLASS_LINGUAL,     /* the tongue does the work; lips and jaw follow the neighbours */
    FM__CLASS_VOWEL,
    FM__CLASS_COUNT
} fm__phoneme_class;

/* The class of a phoneme id (< FM_PHONEME_COUNT). */
fm__phoneme_class fm__phoneme_class_of(uint32_t phoneme);

#endif
