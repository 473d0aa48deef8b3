/* The coarticulation model's parameters and shapes (see coarticulation.h and docs/manual.md
 * section 10.3). */
#include <math.h>
#include <string.h>

#include "coarticulation.h"
#include "constants.h"

fm__articulator fm__articulator_of(uint32_t facs_number, const char *name)
{
    if (facs_number == 0 && name && strcmp(name, "tongue_up") == 0)
        return FM__ART_TONGUE;
    switch (facs_number) {
    case 19: return FM__ART_TONGUE;
    case 26:
    case 27: return FM__ART_JAW;
    case 23:
    case 24:
    case 25:
    case 28: return FM__ART_LIPS;
    case 18:
    case 22: return FM__ART_ROUND;
    case 12:
    case 14:
    case 20: return FM__ART_SPREAD;
    case 10:
    case 16:
    case 17: return FM__ART_RAISE;
    default: return FM__ART_OTHER;
    }
}

/* Rows: classes; columns: jaw, lips, round, spread, raise, other, tongue.
 * Lip consonants outweigh vowels on the articulators they need (and are critical on them,
 * see fm__critical); rounded consonants own rounding (the lips round early for "w" and "sh");
 * lingual consonants leave the lips to their neighbours (the "s" of "sue" is rounded, that of
 * "see" spread); vowels own the jaw against the lingual consonants, which own the tongue
 * (strongly, but not critically: a tip that had to reach the ridge at every T would jump
 * faster than the jaw may). */
static const float DOMINANCE[FM__CLASS_COUNT][FM__ART_COUNT] = {
    /* silence     */ {1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f, 1.0f},
    /* bilabial    */ {20.0f, 20.0f, 1.0f, 2.0f, 20.0f, 1.0f, 1.0f},
    /* labiodental */ {20.0f, 20.0f, 2.0f, 2.0f, 20.0f, 1.0f, 1.0f},
    /* rounded     */ {3.0f, 3.0f, 30.0f, 10.0f, 3.0f, 1.0f, 2.0f},
    /* lingual     */ {3.0f, 2.0f, 0.3f, 0.3f, 1.0f, 1.0f, 8.0f},
    /* vowel       */ {10.0f, 6.0f, 10.0f, 10.0f, 3.0f, 3.0f, 2.0f},
};

int fm__critical(fm__phoneme_class kind, fm__articulator art)
{
    return (kind == FM__CLASS_BILABIAL || kind == FM__CLASS_LABIODENTAL) &&
           (art == FM__ART_JAW || art == FM__ART_LIPS || art == FM__ART_RAISE);
}

/* Seconds beyond the segment's ends. The lip consonants close in over their reach, which sets
 * how fast the mouth shuts for them; rounding is anticipated furthest. */
static const double REACH[FM__CLASS_COUNT] = {0.05, 0.06, 0.06, 0.10, 0.05, 0.08};

float fm__dominance(fm__phoneme_class kind, fm__articulator art) { return DOMINANCE[kind][art]; }

double fm__reach(fm__phoneme_class kind) { return REACH[kind]; }

/* One millisecond more than any segment reaches ahead, so that a phoneme starting at
 * t + lookahead is out of reach by a margin, not by a rounding of t + lookahead. */
double fm__reach_before(void)
{
    double r = FM__PRESENCE_RISE;
    for (int k = 0; k < FM__CLASS_COUNT; k++)
        r = REACH[k] > r ? REACH[k] : r;
    return r + 0.001;
}

double fm__reach_after(void)
{
    double r = FM__PRESENCE_FALL;
    for (int k = 0; k < FM__CLASS_COUNT; k++)
        r = REACH[k] > r ? REACH[k] : r;
    return r;
}

double fm__window(double t, double start, double end, double reach)
{
    double centre = 0.5 * (start + end), half = 0.5 * (end - start);
    double d = fabs(t - centre), flat = 0.5 * half, edge = half + reach;
    if (d <= flat)
        return 1.0;
    if (d >= edge)
        return 0.0;
    return 0.5 * (1.0 + cos(FM_PI * (d - flat) / (edge - flat)));
}

double fm__smoothstep(double u) { return u * u * (3.0 - 2.0 * u); }

double fm__presence_of(double t, double start, double end)
{
    if (t >= start && t <= end)
        return 1.0;
    if (t < start)
        return t > start - FM__PRESENCE_RISE ? fm__smoothstep(1.0 - (start - t) / FM__PRESENCE_RISE)
                                             : 0.0;
    return t < end + FM__PRESENCE_FALL ? fm__smoothstep(1.0 - (t - end) / FM__PRESENCE_FALL) : 0.0;
}
