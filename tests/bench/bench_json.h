/* JSON output shared by the benchmark programs. */
#ifndef FM_BENCH_JSON_H
#define FM_BENCH_JSON_H

#include <math.h>
#include <stdio.h>

/* "key":value followed by `after`; null for a value that is not finite (JSON has no NaN). */
static inline void json_number(const char *key, double v, const char *after)
{
    if (isfinite(v))
        printf("\"%s\":%.17g%s", key, v, after);
    else
        printf("\"%s\":null%s", key, after);
}

#endif
