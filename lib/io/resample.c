/* A Kaiser-windowed sinc resampler (see resample.h for the figures). */
#include "resample.h"

#include <float.h>
#include <math.h>

#define RESAMPLE_PI 3.14159265358979323846

uint64_t fm__resample_count(uint64_t n, uint32_t in_rate, uint32_t out_rate)
{
    /* n < 2^44 and out_rate < 2^20 keep the product below 2^64. */
    return (n * out_rate + in_rate / 2) / in_rate;
}

/* The modified Bessel function of the first kind, order 0, by its power series: the terms
 * shrink fast for the window's arguments (at most beta). */
static double bessel_i0(double x)
{
    double sum = 1.0, term = 1.0, half = x / 2.0;
    for (int k = 1; k < 200; k++) {
        term *= (half / k) * (half / k);
        sum += term;
        if (term < sum * 1e-17)
            break;
    }
    return sum;
}

void fm__resample_table(float *table)
{
    const size_t last = (size_t)FM_RESAMPLE_ZEROS * FM_RESAMPLE_STEPS;
    const double norm = bessel_i0(FM_RESAMPLE_BETA);
    table[0] = 1.0f;
    for (size_t i = 1; i < last; i++) {
        double u = (double)i / FM_RESAMPLE_STEPS; /* in zero crossings of the sinc */
        double r = u / FM_RESAMPLE_ZEROS;
        double window = bessel_i0(FM_RESAMPLE_BETA * sqrt(1.0 - r * r)) / norm;
        table[i] = (float)(sin(RESAMPLE_PI * u) / (RESAMPLE_PI * u) * window);
    }
    /* The kernel ends at zero; the extra entry lets the interpolation read i + 1 at the end. */
    table[last] = 0.0f;
    table[last + 1] = 0.0f;
}

void fm__resample(const float *in, size_t n, uint32_t in_rate, float *out, size_t out_count,
                  uint32_t out_rate, const float *table)
{
    /* Cut-off in cycles per input sample, relative to the input's Nyquist frequency. */
    double fc = (out_rate < in_rate ? (double)out_rate / in_rate : 1.0) * FM_RESAMPLE_ROLL;
    const double end = (double)FM_RESAMPLE_ZEROS * FM_RESAMPLE_STEPS;
    const double steps = fc * FM_RESAMPLE_STEPS; /* table steps per input sample of distance */
    const int64_t reach = (int64_t)(FM_RESAMPLE_ZEROS / fc) + 1;
    for (size_t j = 0; j < out_count; j++) {
        /* The instant j / out_rate in input samples, kept exact as whole and fraction. */
        uint64_t q = (uint64_t)j * in_rate;
        int64_t whole = (int64_t)(q / out_rate);
        double frac = (double)(q % out_rate) / out_rate;
        int64_t lo = whole - reach, hi = whole + reach;
        if (lo < 0)
            lo = 0;
        if (hi > (int64_t)n - 1)
            hi = (int64_t)n - 1;
        double acc = 0.0;
        for (int64_t k = lo; k <= hi; k++) {
            double x = fabs((double)(k - whole) - frac) * steps;
            if (x >= end)
                continue;
            size_t i = (size_t)x;
            double f = x - (double)i;
            double w = table[i] + f * (table[i + 1] - table[i]);
            acc += w * in[k];
        }
        acc *= fc;
        if (acc > FLT_MAX)
            acc = FLT_MAX;
        else if (acc < -FLT_MAX)
            acc = -FLT_MAX;
        out[j] = (float)acc;
    }
}
