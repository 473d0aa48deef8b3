/* The coarticulation model, after Cohen and Massaro (1993): every phoneme segment has, for
 * each articulator, a target (its viseme's value) and a dominance that rises and decays around
 * the segment's centre; at time t each articulator takes the dominance-weighted mean of the
 * targets of the segments around t. Here a dominance has finite support, so that the output at
 * t depends only on segments near t: that is what makes streaming exact. */
#ifndef FM_COARTICULATION_H
#define FM_COARTICULATION_H

#include <stdint.h>

#include "phoneme.h"

/* The articulators a speech action unit belongs to, decided by its FACS number (and, for the
 * tongue raiser, which FACS does not number, by its name "tongue_up"). */
typedef enum fm__articulator {
    FM__ART_JAW,    /* AU26, AU27 */
    FM__ART_LIPS,   /* opening and closing: AU23, AU24, AU25, AU28 */
    FM__ART_ROUND,  /* AU18, AU22 */
    FM__ART_SPREAD, /* AU12, AU14, AU20 */
    FM__ART_RAISE,  /* one lip up or down: AU10, AU16, AU17 */
    FM__ART_OTHER,
    FM__ART_TONGUE, /* AU19, tongue_up */
    FM__ART_COUNT
} fm__articulator;

fm__articulator fm__articulator_of(uint32_t facs_number, const char *name);

/* The dominance of a segment's class over one articulator at the segment's centre. */
float fm__dominance(fm__phoneme_class kind, fm__articulator art);

/* 1 when the class must reach its target on the articulator whatever its neighbours do: the
 * lips shut for P, B, M (jaw, lips, lip raisers) and on the teeth for F, V. Near such a
 * segment the blended value is drawn to the segment's own target by its window, which is 1
 * over the segment's middle half, so the target is met exactly there and approached smoothly.
 * Dominance alone cannot do both: a dominance high enough to win at the centre makes the
 * hand-over from the neighbours abrupt. */
int fm__critical(fm__phoneme_class kind, fm__articulator art);

/* How far (seconds) a segment of this class reaches beyond its own ends. */
double fm__reach(fm__phoneme_class kind);

/* The rest pose's dominance at every time: it keeps the mean defined in gaps and pulls towards
 * rest only where no segment is near. */
#define FM__REST_DOMINANCE 0.02f

/* The shape of a dominance in time for the segment [start, end): 1 over the middle half of the
 * segment, falling as a half cosine (so its slope is continuous) to 0 at `reach` beyond either
 * end. */
double fm__window(double t, double start, double end, double reach);

/* Presence: how much speech owns the mouth. 1 over every spoken (non-silent) segment, eased in
 * over PRESENCE_RISE before it and out over PRESENCE_FALL after it (smoothstep), the largest
 * over all segments. */
#define FM__PRESENCE_RISE 0.12
#define FM__PRESENCE_FALL 0.25
double fm__presence_of(double t, double start, double end);

/* u * u * (3 - 2u): eases from 0 at u = 0 to 1 at u = 1 with zero slope at both ends. */
double fm__smoothstep(double u);

/* The furthest any segment reaches before its start (the look-ahead) and after its end. */
double fm__reach_before(void);
double fm__reach_after(void);

#endif
