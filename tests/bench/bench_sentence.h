/* The speech both speech benchmarks play: one English sentence as timed ARPAbet phonemes,
 * repeated until a track lasts long enough. */
#ifndef FM_BENCH_SENTENCE_H
#define FM_BENCH_SENTENCE_H

#include "facemuscle/facemuscle.h"

typedef struct spoken {
    const char *phoneme;
    double duration; /* seconds */
} spoken;

/* "The quick brown fox jumps over", at a synthesizer's pace, then a pause. */
static const spoken SENTENCE[] = {
    {"DH", 0.05}, {"AH0", 0.06}, {"K", 0.08},  {"W", 0.06},  {"IH1", 0.09}, {"K", 0.08},
    {"B", 0.06},  {"R", 0.06},   {"AW1", 0.2}, {"N", 0.07},  {"F", 0.09},   {"AA1", 0.16},
    {"K", 0.06},  {"S", 0.1},    {"JH", 0.08}, {"AH1", 0.1}, {"M", 0.07},   {"P", 0.06},
    {"S", 0.09},  {"OW1", 0.17}, {"V", 0.06},  {"ER0", 0.1}, {"sil", 0.25},
};

/* Appends the sentence again and again until the track lasts at least `seconds`, then a smile
 * key of `smile` at time 0; *out_length receives the end of the last phoneme. */
static inline fm_result fill_with_sentence(fm_track *track, double seconds, float smile,
                                           double *out_length, fm_error *err)
{
    double t = 0.0;
    fm_result r = FM_OK;
    while (r == FM_OK && t < seconds)
        for (size_t i = 0; r == FM_OK && i < sizeof SENTENCE / sizeof SENTENCE[0]; i++) {
            uint32_t id;
            float weight;
            r = fm_phoneme_find(SENTENCE[i].phoneme, &id, &weight, err);
            if (r == FM_OK)
                r = fm_track_add_phoneme(track, t, t + SENTENCE[i].duration, id, weight, err);
            t += SENTENCE[i].duration;
        }
    if (r == FM_OK)
        r = fm_track_add_expression_key(track, 0.0, "smile", smile, err);
    *out_length = t;
    return r;
}

#endif
