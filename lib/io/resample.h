/* Sample rate conversion for the audio reader: a Kaiser-windowed sinc low-pass evaluated at
 * each output instant, so any rate goes to any rate (no rational ratio needed).
 *
 * The filter cuts at the lower of the two Nyquist frequencies, scaled by FM_RESAMPLE_ROLL so
 * that its transition band ends at that Nyquist frequency: what would alias is in the stop
 * band. The kernel spans FM_RESAMPLE_ZEROS zero crossings of the sinc on each side, with a
 * Kaiser window of beta FM_RESAMPLE_BETA (about 80 dB of stop band), and is read from a table
 * of FM_RESAMPLE_STEPS points per zero crossing with linear interpolation (error near 1e-6).
 * Measured (tests/test_audio.c prints them; 44.1 kHz -> 16 kHz): a 1 kHz tone keeps its
 * amplitude within 0.0001 dB and its phase, the gain is flat (under 0.001 dB) to 6.5 kHz, -0.3
 * dB at 7 kHz, -12 dB at 7.5 kHz, and from 8 kHz on under -87 dB (10 kHz: -94.6 dB). 8 -> 16
 * kHz: flat to 3 kHz, -0.003 dB at 3.4 kHz. Cost: about 2 x ZEROS / ROLL = 70 multiply-adds
 * per input sample going down, per output sample going up (a minute at 44.1 kHz takes about
 * a second on one core).
 *
 * Output sample j is the input signal at time j / out_rate (sample 0 of both at time 0), with
 * the input taken as zero outside its samples. */
#ifndef FM_RESAMPLE_H
#define FM_RESAMPLE_H

#include <stddef.h>
#include <stdint.h>

#define FM_RESAMPLE_ZEROS 32
#define FM_RESAMPLE_STEPS 512
#define FM_RESAMPLE_BETA 7.857
#define FM_RESAMPLE_ROLL 0.92

/* Floats of the kernel table fm__resample_table fills. */
#define FM_RESAMPLE_TABLE_SIZE ((size_t)FM_RESAMPLE_ZEROS * FM_RESAMPLE_STEPS + 2)

/* The number of samples n input samples become: round(n * out_rate / in_rate), halves up,
 * so that the duration is kept to within half an output sample. n must be below 2^44 and the
 * rates nonzero (no overflow then). */
uint64_t fm__resample_count(uint64_t n, uint32_t in_rate, uint32_t out_rate);

/* Fills table (FM_RESAMPLE_TABLE_SIZE floats) with the windowed sinc. */
void fm__resample_table(float *table);

/* Writes out_count samples of `in` (n samples at in_rate) at out_rate into out, using the
 * table. The rates must be nonzero and j * in_rate fit 64 bits for every output j. Results
 * are clamped to the finite float range (huge float input could ring past it). */
void fm__resample(const float *in, size_t n, uint32_t in_rate, float *out, size_t out_count,
                  uint32_t out_rate, const float *table);

#endif
