/* Idle motion: blinks, gaze fixations and saccades, brow drift and breathing as action unit
 * values (facemuscle.h, "Idle motion"; docs/manual.md section 15).
 *
 * Every event of the span [0, duration) is drawn once, at creation, from a generator of our
 * own seeded by desc->seed; evaluating is then a pure function of time: a binary search for
 * the current blink, fixation and breath, and smooth curves of basic arithmetic only (no libm
 * transcendentals), so the same seed and time give the same bits on every machine.
 *
 * The span is a circle: each kind of event is spaced by gaps that sum to the duration exactly
 * (split), so the gap from the last event across the wrap to the first is a gap like any
 * other, and the brows' waves complete a whole number of cycles in it. Each kind draws from
 * its own stream, so leaving one out (a flag) changes none of the others. */
#include <math.h>
#include <string.h>

#include "block.h"
#include "error.h"
#include "idle.h"
#include "rig.h"

#define NONE UINT32_MAX
#define KNOWN_FLAGS (FM_IDLE_NO_BLINKS | FM_IDLE_NO_GAZE | FM_IDLE_NO_BROWS | FM_IDLE_NO_BREATH)
#define MAX_DURATION 86400.0
/* The most events of one kind a schedule holds: 2^20 (24 MB of blinks at most). */
#define MAX_EVENTS 1048576.0

/* A blink closes over its first third and opens over the rest; a half blink's depth. */
#define CLOSING_SHARE (1.0 / 3.0)
#define HALF_DEPTH_MIN 0.4
#define HALF_DEPTH_MAX 0.7
/* Fixations last FIXATION_MIN to FIXATION_MAX seconds, each reached by a saccade. */
#define FIXATION_MIN 0.3
#define FIXATION_MAX 2.5
#define SACCADE 0.04
/* Each breath lasts the period jittered by up to this share; it inhales over its first 40%. */
#define BREATH_JITTER 0.15
#define INHALE_SHARE 0.4
/* The brows: per unit, a sum of waves of these periods (seconds, before they are fitted to the
 * duration) and weights (summing to 1, the slowest the largest). */
#define BROW_WAVES 3
static const double brow_periods[2][BROW_WAVES] = {{10.7, 5.3, 3.1}, {9.1, 7.1, 3.7}};
static const double brow_weights[BROW_WAVES] = {0.5, 0.3, 0.2};

/* The streams of the generator, one per kind of motion. */
enum { STREAM_BLINKS = 1, STREAM_GAZE, STREAM_BROWS, STREAM_BREATH };

typedef struct fixation {
    double start; /* the saccade towards x, y begins */
    float x, y;   /* yaw (towards AU61) and pitch (towards AU63), within gaze_range */
} fixation;

typedef struct brow_wave {
    double cycles; /* whole cycles in the duration */
    double phase;  /* in cycles */
} brow_wave;

struct fm_idle {
    fm_allocator allocator;
    size_t block_size;
    const fm_rig *rig;
    uint32_t unit_count;
    uint32_t flags;
    double duration;
    float gaze_range, brow_amplitude, breath_amplitude;
    /* The units driven, NONE where the rig lacks one or a flag leaves its motion out. */
    uint32_t blink_units[2]; /* AU45 alone, or AU45L and AU45R */
    uint32_t gaze_units[4];  /* AU61 left, AU62 right, AU63 up, AU64 down */
    uint32_t brow_units[2];  /* AU1, AU2 */
    uint32_t breath_unit;    /* AU26 */
    brow_wave brows[2][BROW_WAVES];
    /* The schedule, each ascending in start, every start in [0, duration). */
    uint32_t blink_count, fixation_count, breath_count;
    fm_idle_blink *blinks;
    fixation *fixations;
    double *breaths; /* breath starts; a breath ends where the next begins */
};

/* ---- the generator ------------------------------------------------------------------------ */

/* SplitMix64: a counter stepped by an odd constant and mixed; integer arithmetic only. */
typedef struct rng {
    uint64_t state;
} rng;

static uint64_t next_bits(rng *r)
{
    uint64_t z = (r->state += UINT64_C(0x9E3779B97F4A7C15));
    z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
    z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
    return z ^ (z >> 31);
}

/* Uniform in [0, 1), from the top 53 bits: exact in a double. */
static double uniform(rng *r) { return (double)(next_bits(r) >> 11) * (1.0 / 9007199254740992.0); }

static double uniform_in(rng *r, double lo, double hi) { return lo + (hi - lo) * uniform(r); }

static rng stream(uint32_t seed, uint32_t which)
{
    rng r = {((uint64_t)seed << 32 | which) * UINT64_C(0xD1B54A32D192ED03)};
    next_bits(&r);
    return r;
}

/* ---- curves ------------------------------------------------------------------------------- */

/* 0 at 0, 1 at 1, flat at both ends; x clamped to [0, 1]. */
static double smooth(double x)
{
    x = x < 0.0 ? 0.0 : (x > 1.0 ? 1.0 : x);
    return x * x * (3.0 - 2.0 * x);
}

/* A smooth wave of period 1 in [0, 1]: 0 at whole x, 1 at halves (within 0.01 of
 * (1 - cos 2 pi x) / 2, without cos). */
static double wave(double x)
{
    double f = x - floor(x);
    return smooth(f < 0.5 ? 2.0 * f : 2.0 - 2.0 * f);
}

/* A pulse over s in [0, 1]: rises to 1 at s = peak, falls back to 0 at s = 1. */
static double pulse(double s, double peak)
{
    return s < peak ? smooth(s / peak) : 1.0 - smooth((s - peak) / (1.0 - peak));
}

static float clamp_to(double v, float hi)
{
    float f = (float)v;
    return f < 0.0f ? 0.0f : (f > hi ? hi : f);
}

/* ---- the schedule ------------------------------------------------------------------------- */

/* The double `start` of event i in an array of structs that each begin with it. */
static double *start_at(void *base, size_t stride, uint32_t i)
{
    return (double *)(void *)((unsigned char *)base + (size_t)i * stride);
}

/* Splits the circle [0, total) into gaps drawn uniform in [lo, hi] whose sum is total: gaps are
 * drawn while they fit, and the remainder becomes one more gap when it lies in [lo, hi], or is
 * spread over the others in proportion to their room (up to hi, or down to lo to make room for
 * a gap of lo), which keeps each within [lo, hi]. When no whole number of gaps in [lo, hi]
 * makes total (the caller checks this for blinks) the gaps are all equal. The events then
 * start at a random phase within the last gap, so the wrap gap is the last one.
 * base == NULL counts only; else each start is written at base + i * stride (the gaps first,
 * in the same places). The draws do not depend on base, so both runs agree. Returns the
 * count (at least 1). */
static uint32_t split(rng *r, double total, double lo, double hi, void *base, size_t stride)
{
    uint32_t n = 0;
    double sum = 0.0;
    for (;;) {
        double g = uniform_in(r, lo, hi);
        if (sum + g > total)
            break;
        if (base)
            *start_at(base, stride, n) = g;
        sum += g;
        n++;
    }
    double rest = total - sum;
    double phase = uniform(r);
    uint32_t m;
    if (rest >= lo || rest == 0.0) {
        m = rest == 0.0 ? n : n + 1;
        if (base && rest != 0.0)
            *start_at(base, stride, n) = rest;
    } else if (n > 0 && (double)n * hi - sum >= rest) {
        m = n; /* stretch the gaps by rest in all */
        double room = (double)n * hi - sum;
        for (uint32_t i = 0; base && i < n; i++) {
            double *g = start_at(base, stride, i);
            *g += rest * (hi - *g) / room;
        }
    } else if ((double)(n + 1) * lo <= total) {
        m = n + 1; /* a gap of lo at the end, shrinking the others by lo - rest in all */
        double room = sum - (double)n * lo;
        for (uint32_t i = 0; base && i < n; i++) {
            double *g = start_at(base, stride, i);
            *g -= (lo - rest) * (*g - lo) / room;
        }
        if (base)
            *start_at(base, stride, n) = lo;
    } else {
        double c = floor(total / (0.5 * (lo + hi)) + 0.5);
        m = c < 1.0 ? 1u : (uint32_t)c;
        for (uint32_t i = 0; base && i < m; i++)
            *start_at(base, stride, i) = total / m;
    }
    if (!base)
        return m;
    /* Gaps to starts: the first at 0.9 * phase of the last gap (well clear of the wrap). */
    double t = 0.9 * phase * *start_at(base, stride, m - 1);
    for (uint32_t i = 0; i < m; i++) {
        double *g = start_at(base, stride, i);
        double next = t + *g;
        *g = t;
        t = next;
    }
    return m;
}

/* Whether a whole number of gaps in [lo, hi] can make total. */
static int splittable(double total, double lo, double hi)
{
    return ceil(total / hi) <= floor(total / lo);
}

/* The counts of each kind of event (c) or the events themselves (idle's arrays set). */
typedef struct counts {
    uint32_t blinks, fixations, breaths;
} counts;

static counts draw(const fm_idle_desc *d, fm_idle *idle)
{
    counts c = {0, 0, 0};
    int fill = idle != NULL;
    double total = d->duration;
    if (!(d->flags & FM_IDLE_NO_BLINKS)) {
        rng r = stream(d->seed, STREAM_BLINKS);
        c.blinks = split(&r, total, d->blink_interval_min, d->blink_interval_max,
                         fill ? idle->blinks : NULL, sizeof(fm_idle_blink));
        for (uint32_t i = 0; fill && i < c.blinks; i++) {
            fm_idle_blink *b = &idle->blinks[i];
            b->duration = uniform_in(&r, d->blink_duration_min, d->blink_duration_max);
            int half = uniform(&r) < d->half_blink_share;
            b->depth = half ? (float)uniform_in(&r, HALF_DEPTH_MIN, HALF_DEPTH_MAX) : 1.0f;
            b->reserved = 0;
        }
    }
    if (!(d->flags & FM_IDLE_NO_GAZE)) {
        rng r = stream(d->seed, STREAM_GAZE);
        c.fixations = split(&r, total, FIXATION_MIN, FIXATION_MAX, fill ? idle->fixations : NULL,
                            sizeof(fixation));
        for (uint32_t i = 0; fill && i < c.fixations; i++) {
            /* A point of the unit disc, pulled towards the centre (radius squared), scaled. */
            double x, y, r2;
            do {
                x = uniform_in(&r, -1.0, 1.0);
                y = uniform_in(&r, -1.0, 1.0);
                r2 = x * x + y * y;
            } while (r2 > 1.0);
            double s = d->gaze_range * sqrt(r2);
            idle->fixations[i].x = (float)(s * x);
            idle->fixations[i].y = (float)(s * y);
        }
    }
    if (!(d->flags & FM_IDLE_NO_BREATH)) {
        rng r = stream(d->seed, STREAM_BREATH);
        double p = d->breath_period;
        c.breaths = split(&r, total, (1.0 - BREATH_JITTER) * p, (1.0 + BREATH_JITTER) * p,
                          fill ? idle->breaths : NULL, sizeof(double));
    }
    if (fill && !(d->flags & FM_IDLE_NO_BROWS)) {
        rng r = stream(d->seed, STREAM_BROWS);
        for (int u = 0; u < 2; u++)
            for (int k = 0; k < BROW_WAVES; k++) {
                double cycles = floor(total / brow_periods[u][k] + 0.5);
                idle->brows[u][k].cycles = cycles < 1.0 ? 1.0 : cycles;
                idle->brows[u][k].phase = uniform(&r);
            }
    }
    return c;
}

/* ---- creation ----------------------------------------------------------------------------- */

void fm_idle_desc_default(fm_idle_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = sizeof *desc;
    desc->blink_interval_min = 2.0f;
    desc->blink_interval_max = 10.0f;
    desc->blink_duration_min = 0.1f;
    desc->blink_duration_max = 0.4f;
    desc->half_blink_share = 0.2f;
    desc->gaze_range = 0.25f;
    desc->brow_amplitude = 0.06f;
    desc->breath_amplitude = 0.03f;
    desc->breath_period = 4.5f;
    desc->duration = 600.0;
}

#define FN "fm_idle_create"

static fm_result check_finite(const fm_idle_desc *d, fm_error *err)
{
    const struct {
        const char *name;
        double value;
    } fields[] = {
        {"blink_interval_min", d->blink_interval_min},
        {"blink_interval_max", d->blink_interval_max},
        {"blink_duration_min", d->blink_duration_min},
        {"blink_duration_max", d->blink_duration_max},
        {"half_blink_share", d->half_blink_share},
        {"gaze_range", d->gaze_range},
        {"brow_amplitude", d->brow_amplitude},
        {"breath_amplitude", d->breath_amplitude},
        {"breath_period", d->breath_period},
        {"duration", d->duration},
    };
    for (size_t i = 0; i < sizeof fields / sizeof fields[0]; i++)
        if (!isfinite(fields[i].value))
            return fm__fail(err, FM_ERR_NOT_FINITE, FN ": desc->%s is not finite (got %g)",
                            fields[i].name, fields[i].value);
    return FM_OK;
}

static fm_result check_unit(const char *name, float value, fm_error *err)
{
    if (value >= 0.0f && value <= 1.0f)
        return FM_OK;
    return fm__fail(err, FM_ERR_RANGE, FN ": desc->%s must be in [0, 1] (got %g)", name,
                    (double)value);
}

static fm_result check_desc(const fm_idle_desc *d, fm_error *err)
{
    if (d->flags & ~KNOWN_FLAGS)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": desc->flags 0x%x has unknown bits 0x%x",
                        (unsigned)d->flags, (unsigned)(d->flags & ~KNOWN_FLAGS));
    if (d->reserved != 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": desc->reserved must be 0 (got %u)",
                        (unsigned)d->reserved);
    fm_result r = check_finite(d, err);
    if (r != FM_OK)
        return r;
    double imin = d->blink_interval_min, imax = d->blink_interval_max;
    double dmin = d->blink_duration_min, dmax = d->blink_duration_max;
    if (dmin <= 0.0)
        return fm__fail(err, FM_ERR_RANGE, FN ": desc->blink_duration_min must be > 0 (got %g)",
                        dmin);
    if (dmin > dmax)
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->blink_duration_min %g is above desc->blink_duration_max %g",
                        dmin, dmax);
    if (imin < dmax)
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->blink_interval_min must be at least desc->blink_duration_max "
                           "%g, so that a blink ends before the next begins (got %g)",
                        dmax, imin);
    if (imin > imax)
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->blink_interval_min %g is above desc->blink_interval_max %g",
                        imin, imax);
    if ((r = check_unit("half_blink_share", d->half_blink_share, err)) != FM_OK ||
        (r = check_unit("gaze_range", d->gaze_range, err)) != FM_OK ||
        (r = check_unit("brow_amplitude", d->brow_amplitude, err)) != FM_OK ||
        (r = check_unit("breath_amplitude", d->breath_amplitude, err)) != FM_OK)
        return r;
    double total = d->duration;
    if (!(total > 0.0 && total <= MAX_DURATION))
        return fm__fail(err, FM_ERR_RANGE, FN ": desc->duration must be in (0, %g] (got %g)",
                        MAX_DURATION, total);
    if (total < 2.0 * imax)
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->duration %g is shorter than two blink intervals (2 * "
                           "desc->blink_interval_max %g)",
                        total, imax);
    if (total / imin > MAX_EVENTS)
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->blink_interval_min %g is too short for desc->duration %g "
                           "(more than %.0f blinks)",
                        imin, total, MAX_EVENTS);
    if (!splittable(total, imin, imax))
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->duration %g is no whole number of blink intervals in "
                           "[%g, %g], so the schedule could not repeat seamlessly",
                        total, imin, imax);
    double p = d->breath_period;
    if (!(p > 0.0 && p <= total))
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->breath_period must be in (0, desc->duration %g] (got %g)",
                        total, p);
    if (total / ((1.0 - BREATH_JITTER) * p) > MAX_EVENTS)
        return fm__fail(err, FM_ERR_RANGE,
                        FN ": desc->breath_period %g is too short for desc->duration %g (more "
                           "than %.0f breaths)",
                        p, total, MAX_EVENTS);
    return FM_OK;
}

/* The index of a unit by name, or NONE (also when `off`). */
static uint32_t unit_of(const fm_rig *rig, const char *name, int off)
{
    uint32_t index;
    if (off || fm_rig_find_action_unit(rig, name, &index) != FM_OK)
        return NONE;
    return index;
}

static void find_units(fm_idle *idle, const fm_rig *rig, uint32_t flags)
{
    int no_blinks = (flags & FM_IDLE_NO_BLINKS) != 0;
    idle->blink_units[0] = unit_of(rig, "AU45", no_blinks);
    idle->blink_units[1] = NONE;
    if (idle->blink_units[0] == NONE) {
        idle->blink_units[0] = unit_of(rig, "AU45L", no_blinks);
        idle->blink_units[1] = unit_of(rig, "AU45R", no_blinks);
    }
    static const char *const gaze[4] = {"AU61", "AU62", "AU63", "AU64"};
    for (int i = 0; i < 4; i++)
        idle->gaze_units[i] = unit_of(rig, gaze[i], (flags & FM_IDLE_NO_GAZE) != 0);
    idle->brow_units[0] = unit_of(rig, "AU1", (flags & FM_IDLE_NO_BROWS) != 0);
    idle->brow_units[1] = unit_of(rig, "AU2", (flags & FM_IDLE_NO_BROWS) != 0);
    idle->breath_unit = unit_of(rig, "AU26", (flags & FM_IDLE_NO_BREATH) != 0);
}

/* The block: the struct, then the schedule's arrays. idle is scratch while sizing. */
static void plan(fm__layout *l, fm_idle *idle, const counts *c)
{
    FM_LAYOUT_TAKE(l, idle->blinks, c->blinks);
    FM_LAYOUT_TAKE(l, idle->fixations, c->fixations);
    FM_LAYOUT_TAKE(l, idle->breaths, c->breaths);
}

fm_result fm_idle_create(const fm_rig *rig, const fm_idle_desc *desc, fm_idle **out, fm_error *err)
{
    if (out)
        *out = NULL;
    if (!rig || !out)
        return fm__fail(err, FM_ERR_INVALID_ARG, FN ": rig and out must not be NULL");
    fm_idle_desc d;
    fm_idle_desc_default(&d);
    fm_result r = fm__desc_read(err, FN, "desc", &d, sizeof d, desc);
    if (r == FM_OK)
        r = check_desc(&d, err);
    if (r != FM_OK)
        return r;
    counts c = draw(&d, NULL);
    fm_allocator a;
    fm__allocator_resolve(d.allocator, &a);
    fm_idle sizing;
    fm__layout l = fm__layout_sizing();
    fm__layout_take(&l, 1, sizeof sizing);
    plan(&l, &sizing, &c);
    void *block = l.overflow ? NULL : fm__alloc(&a, l.size);
    if (!block)
        return fm__fail(err, FM_ERR_OUT_OF_MEMORY, FN ": out of memory");
    size_t size = l.size;
    l = fm__layout_over(block);
    fm_idle *idle = fm__layout_take(&l, 1, sizeof *idle);
    memset(idle, 0, sizeof *idle);
    plan(&l, idle, &c);
    idle->allocator = a;
    idle->block_size = size;
    idle->rig = rig;
    idle->unit_count = rig->action_unit_count;
    idle->flags = d.flags;
    idle->duration = d.duration;
    idle->gaze_range = d.gaze_range;
    idle->brow_amplitude = d.brow_amplitude;
    idle->breath_amplitude = d.breath_amplitude;
    idle->blink_count = c.blinks;
    idle->fixation_count = c.fixations;
    idle->breath_count = c.breaths;
    draw(&d, idle);
    find_units(idle, rig, d.flags);
    *out = idle;
    fm__ok(err);
    return FM_OK;
}

void fm_idle_destroy(fm_idle *idle)
{
    if (idle)
        fm__free(&idle->allocator, idle, idle->block_size);
}

/* ---- evaluation --------------------------------------------------------------------------- */

/* The event of a circular schedule (n >= 1 ascending starts) under way at t in [0, total):
 * the last to start at or before t, or the last of all when t comes before the first (it began
 * before the wrap). *local receives the time since it started. */
static uint32_t find(const void *base, size_t stride, uint32_t n, double t, double total,
                     double *local)
{
    const unsigned char *p = base;
    uint32_t lo = 0, hi = n; /* the answer + 1 lies in [lo, hi] */
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2;
        double s;
        memcpy(&s, p + (size_t)mid * stride, sizeof s);
        if (s <= t)
            lo = mid + 1;
        else
            hi = mid;
    }
    uint32_t k = lo == 0 ? n - 1 : lo - 1;
    double s;
    memcpy(&s, p + (size_t)k * stride, sizeof s);
    *local = lo == 0 ? t + total - s : t - s;
    return k;
}

static void add(float *values, uint32_t unit, float v)
{
    if (unit != NONE)
        values[unit] = v;
}

static void eval_blinks(const fm_idle *idle, double t, float *values)
{
    if (idle->blink_count == 0)
        return;
    double local;
    const fm_idle_blink *b =
        &idle->blinks[find(idle->blinks, sizeof *b, idle->blink_count, t, idle->duration, &local)];
    float v = 0.0f;
    if (local < b->duration)
        v = clamp_to(b->depth * pulse(local / b->duration, CLOSING_SHARE), b->depth);
    add(values, idle->blink_units[0], v);
    add(values, idle->blink_units[1], v);
}

static void eval_gaze(const fm_idle *idle, double t, float *values)
{
    uint32_t n = idle->fixation_count;
    if (n == 0)
        return;
    double local;
    uint32_t k = find(idle->fixations, sizeof(fixation), n, t, idle->duration, &local);
    const fixation *to = &idle->fixations[k], *from = &idle->fixations[k == 0 ? n - 1 : k - 1];
    double s = smooth(local / SACCADE);
    double x = from->x + (to->x - from->x) * s, y = from->y + (to->y - from->y) * s;
    float range = idle->gaze_range;
    add(values, idle->gaze_units[0], clamp_to(x, range));
    add(values, idle->gaze_units[1], clamp_to(-x, range));
    add(values, idle->gaze_units[2], clamp_to(y, range));
    add(values, idle->gaze_units[3], clamp_to(-y, range));
}

static void eval_brows(const fm_idle *idle, double t, float *values)
{
    double at = t / idle->duration; /* in [0, 1): the waves have whole cycles in the span */
    for (int u = 0; u < 2; u++) {
        if (idle->brow_units[u] == NONE)
            continue;
        double sum = 0.0;
        for (int k = 0; k < BROW_WAVES; k++)
            sum += brow_weights[k] * wave(at * idle->brows[u][k].cycles + idle->brows[u][k].phase);
        values[idle->brow_units[u]] = clamp_to(idle->brow_amplitude * sum, idle->brow_amplitude);
    }
}

static void eval_breath(const fm_idle *idle, double t, float *values)
{
    uint32_t n = idle->breath_count;
    if (n == 0 || idle->breath_unit == NONE)
        return;
    double local;
    uint32_t k = find(idle->breaths, sizeof(double), n, t, idle->duration, &local);
    double end = k + 1 < n ? idle->breaths[k + 1] : idle->breaths[0] + idle->duration;
    double s = local / (end - idle->breaths[k]);
    float amp = idle->breath_amplitude;
    values[idle->breath_unit] = clamp_to(amp * pulse(s, INHALE_SHARE), amp);
}

fm_result fm_idle_evaluate(const fm_idle *idle, double time, float *unit_values, uint32_t count)
{
    if (!idle || (!unit_values && count > 0) || count != idle->unit_count)
        return FM_ERR_INVALID_ARG;
    if (!isfinite(time))
        return FM_ERR_NOT_FINITE;
    double total = idle->duration;
    double t = fmod(time, total); /* exact */
    if (t < 0.0)
        t += total;
    if (t >= total) /* a tiny negative t rounded up to the duration: the wrap, 0 */
        t = 0.0;
    if (count)
        memset(unit_values, 0, (size_t)count * sizeof(float));
    eval_blinks(idle, t, unit_values);
    eval_gaze(idle, t, unit_values);
    eval_brows(idle, t, unit_values);
    eval_breath(idle, t, unit_values);
    return FM_OK;
}

/* ---- queries ------------------------------------------------------------------------------ */

fm_result fm_idle_get_info(const fm_idle *idle, fm_idle_info *info)
{
    if (!idle)
        return FM_ERR_INVALID_ARG;
    fm_idle_info local;
    memset(&local, 0, sizeof local);
    local.struct_size = sizeof local;
    local.blink_count = idle->blink_count;
    local.fixation_count = idle->fixation_count;
    local.duration = idle->duration;
    local.rig = idle->rig;
    return fm__info_write(info, &local, sizeof local);
}

fm_result fm_idle_get_blink(const fm_idle *idle, uint32_t index, fm_idle_blink *out)
{
    if (!idle || !out)
        return FM_ERR_INVALID_ARG;
    if (index >= idle->blink_count)
        return FM_ERR_INDEX_RANGE;
    *out = idle->blinks[index];
    return FM_OK;
}

const fm_rig *fm__idle_rig(const fm_idle *idle) { return idle ? idle->rig : NULL; }

int fm__idle_is_blink_unit(const fm_idle *idle, uint32_t unit)
{
    return idle && unit != NONE && (unit == idle->blink_units[0] || unit == idle->blink_units[1]);
}
