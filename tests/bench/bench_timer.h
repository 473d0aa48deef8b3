/* Timing helpers shared by the benchmark programs: a monotonic clock in nanoseconds, medians,
 * and the clock's own cost, which every timed figure includes. */
#ifndef FM_BENCH_TIMER_H
#define FM_BENCH_TIMER_H

#include <stdint.h>
#include <stdlib.h>
#include <time.h>

static inline uint64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000000u + (uint64_t)ts.tv_nsec;
}

static inline int compare_doubles(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y ? 1 : 0;
}

/* Sorts v in place and returns its median. */
static inline double median(double *v, uint32_t n)
{
    qsort(v, n, sizeof *v, compare_doubles);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* Median cost of one pair of back-to-back clock readings. */
static inline double timer_overhead_ns(void)
{
    enum { N = 1001 };
    double d[N];
    for (int i = 0; i < N; i++) {
        uint64_t t0 = now_ns();
        uint64_t t1 = now_ns();
        d[i] = (double)(t1 - t0);
    }
    return median(d, N);
}

#endif
