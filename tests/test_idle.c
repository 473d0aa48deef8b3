/* Idle motion (lib/face/idle.c): reproducible by seed; blinks, fixations and breaths in their
 * stated ranges; seamless at the wrap; every value within [0, 1] and its unit's amplitude;
 * units the rig lacks skipped; flags removing their motion and nothing else; the blink list
 * agreeing with the values; every error, with nothing written and nothing leaked; and a face
 * fed only idle motion staying within its muscles' ranges. */
#include <math.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "fm_test.h"

/* ---- rigs ---------------------------------------------------------------------------------- */

/* A small rig over a grid: its action units, by the names given, each on the muscle "lift". */
typedef struct small_rig {
    fm_mesh *mesh;
    fm_muscles *layer;
    fm_rig *rig;
    uint32_t count;
} small_rig;

static void open_small(small_rig *s, const char *const *names, uint32_t count)
{
    s->mesh = fm_test_grid(4, 0.5f);
    assert_non_null(s->mesh);
    fm_muscle_desc m;
    fm_muscle_desc_default(&m, FM_MUSCLE_LINEAR);
    m.name = "lift";
    m.target[1] = 1.0f;
    m.radius = 1.5f;
    s->layer = fm_test_layer(s->mesh, &m, 1, FM_COMBINE_ADDITIVE);
    static const char *const muscle[1] = {"lift"};
    static const float weight[1] = {1.0f};
    fm_action_unit_desc units[16];
    assert_true(count <= COUNT_OF(units));
    for (uint32_t i = 0; i < count; i++)
        units[i] = fm_test_action_unit(names[i], muscle, weight, 1);
    s->rig = fm_test_rig(s->layer, units, count);
    s->count = count;
}

static void close_small(small_rig *s)
{
    fm_rig_destroy(s->rig);
    fm_muscles_destroy(s->layer);
    fm_mesh_destroy(s->mesh);
}

/* Every unit the generator drives, and one it does not ("other"), on the small rig. */
static const char *const all_units[] = {"other", "AU1",  "AU2",  "AU26", "AU45",
                                        "AU61",  "AU62", "AU63", "AU64"};
enum { U_OTHER, U_AU1, U_AU2, U_AU26, U_AU45, U_AU61, U_AU62, U_AU63, U_AU64, U_COUNT };

static fm_idle *make_idle(const fm_rig *rig, const fm_idle_desc *d)
{
    fm_idle *idle = NULL;
    fm_error err;
    fm_result r = fm_idle_create(rig, d, &idle, &err);
    if (r != FM_OK)
        fail_msg("fm_idle_create: %s", err.message);
    assert_non_null(idle);
    return idle;
}

static fm_idle_desc seeded(uint32_t seed)
{
    fm_idle_desc d;
    fm_idle_desc_default(&d);
    d.seed = seed;
    return d;
}

static void eval_at(const fm_idle *idle, double t, float *values, uint32_t count)
{
    assert_int_equal(fm_idle_evaluate(idle, t, values, count), FM_OK);
}

static fm_idle_info info_of(const fm_idle *idle)
{
    fm_idle_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(fm_idle_get_info(idle, &info), FM_OK);
    return info;
}

static fm_idle_blink blink_of(const fm_idle *idle, uint32_t i)
{
    fm_idle_blink b;
    assert_int_equal(fm_idle_get_blink(idle, i, &b), FM_OK);
    return b;
}

/* ---- reproducibility ----------------------------------------------------------------------- */

static void same_seed_gives_the_same_bits_and_another_seed_other_values(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(1234);
    fm_idle *a = make_idle(s.rig, &d), *b = make_idle(s.rig, &d);
    d.seed = 1235;
    fm_idle *c = make_idle(s.rig, &d);
    float va[U_COUNT], vb[U_COUNT], vc[U_COUNT];
    uint32_t differing = 0;
    for (int i = 0; i < 2000; i++) {
        double t = i * 0.3;
        eval_at(a, t, va, U_COUNT);
        eval_at(b, t, vb, U_COUNT);
        eval_at(c, t, vc, U_COUNT);
        assert_memory_equal(va, vb, sizeof va);
        differing += memcmp(va, vc, sizeof va) != 0;
    }
    /* The brows and the gaze differ at nearly every time between two seeds. */
    assert_above(differing, 1900);
    fm_idle_info ia = info_of(a), ic = info_of(c);
    assert_true(ia.blink_count != ic.blink_count || blink_of(a, 0).start != blink_of(c, 0).start);
    fm_idle_destroy(a);
    fm_idle_destroy(b);
    fm_idle_destroy(c);
    close_small(&s);
}

/* The bits on every machine: FNV-1a over the bits of every value at 2000 times for seed 1,
 * as recorded on x86-64. The generator uses integer arithmetic and IEEE basic operations only
 * (no libm transcendentals), so the cross-compiled builds must give the same digest; a change
 * to the generator changes it on purpose (record the new one). */
static void the_values_are_the_same_bits_on_every_machine(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(1);
    fm_idle *idle = make_idle(s.rig, &d);
    uint64_t digest = UINT64_C(0xcbf29ce484222325);
    float v[U_COUNT];
    for (int k = 0; k < 2000; k++) {
        eval_at(idle, k * 0.2999 - 17.0, v, U_COUNT);
        for (int u = 0; u < U_COUNT; u++) {
            uint32_t b = fm_test_bits(v[u]);
            for (int byte = 0; byte < 4; byte++)
                digest = (digest ^ ((b >> (8 * byte)) & 0xffu)) * UINT64_C(0x100000001b3);
        }
    }
    if (digest != UINT64_C(0xe9f141e8bd859697))
        fail_msg("digest 0x%016llx", (unsigned long long)digest);
    fm_idle_destroy(idle);
    close_small(&s);
}

/* ---- blinks -------------------------------------------------------------------------------- */

/* Tolerance of a gap or start computed from sums of up to a few hundred doubles near 600. */
#define GAP_TOL 1e-9

/* Checks the blink list of idle against d's ranges, the wrap gap included; returns the share
 * of half blinks. */
static double check_blinks(const fm_idle *idle, const fm_idle_desc *d)
{
    fm_idle_info info = info_of(idle);
    uint32_t n = info.blink_count, half = 0;
    /* n gaps in [min, max] sum to the duration. */
    assert_true(n >= (uint32_t)floor(d->duration / d->blink_interval_max));
    assert_true(n <= (uint32_t)ceil(d->duration / d->blink_interval_min));
    for (uint32_t i = 0; i < n; i++) {
        fm_idle_blink b = blink_of(idle, i), next = blink_of(idle, (i + 1) % n);
        double gap = next.start - b.start + (i + 1 == n ? d->duration : 0.0);
        assert_between(b.start, -GAP_TOL, d->duration);
        assert_between(gap, d->blink_interval_min - GAP_TOL, d->blink_interval_max + GAP_TOL);
        assert_between(b.duration, d->blink_duration_min - 1e-7, d->blink_duration_max + 1e-7);
        if (b.depth != 1.0f) {
            assert_between(b.depth, 0.4 - 1e-7, 0.7 + 1e-7);
            half++;
        }
    }
    return (double)half / n;
}

static void blinks_fall_in_the_stated_ranges(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    for (uint32_t seed = 0; seed < 8; seed++) {
        fm_idle_desc d = seeded(seed);
        fm_idle *idle = make_idle(s.rig, &d);
        double share = check_blinks(idle, &d);
        /* About 100 blinks in 600 s (mean interval 6 s): the share of half blinks is within
         * 4 standard deviations of a binomial's around the setting. */
        uint32_t n = info_of(idle).blink_count;
        assert_near(share, d.half_blink_share, 4.0 * sqrt(0.2 * 0.8 / n));
        fm_idle_destroy(idle);
    }
    /* Other settings: short intervals, a half share of half blinks, a short span. */
    fm_idle_desc d = seeded(7);
    d.blink_interval_min = 0.5f;
    d.blink_interval_max = 0.8f;
    d.blink_duration_min = 0.2f;
    d.blink_duration_max = 0.5f;
    d.half_blink_share = 0.5f;
    fm_idle *idle = make_idle(s.rig, &d);
    uint32_t n = info_of(idle).blink_count;
    assert_above(n, 700); /* 600 / 0.8 */
    assert_near(check_blinks(idle, &d), 0.5, 4.0 * sqrt(0.25 / n));
    fm_idle_destroy(idle);
    d = seeded(3);
    d.duration = 23.0;
    idle = make_idle(s.rig, &d);
    check_blinks(idle, &d);
    fm_idle_destroy(idle);
    close_small(&s);
}

static void blink_values_follow_the_blink_list(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(42);
    fm_idle *idle = make_idle(s.rig, &d);
    uint32_t n = info_of(idle).blink_count;
    float v[U_COUNT];
    for (uint32_t i = 0; i < n; i++) {
        fm_idle_blink b = blink_of(idle, i);
        /* The peak: the depth, a third of the way through (closing faster than opening). */
        eval_at(idle, b.start + b.duration / 3.0, v, U_COUNT);
        assert_near(v[U_AU45], b.depth, 1e-6);
        /* Within the blink the value never exceeds the depth, and rises to the peak then
         * falls; past the end and halfway to the next blink it is 0. */
        float last = 0.0f;
        for (int k = 1; k < 100; k++) {
            double f = k / 100.0;
            eval_at(idle, b.start + f * b.duration, v, U_COUNT);
            assert_at_most(v[U_AU45], b.depth);
            if (f < 1.0 / 3.0 - 0.01)
                assert_above(v[U_AU45], last);
            else if (f > 1.0 / 3.0 + 0.01)
                assert_below(v[U_AU45], last);
            last = v[U_AU45];
        }
        eval_at(idle, b.start + b.duration + 1e-6, v, U_COUNT);
        assert_float_exact(v[U_AU45], 0.0f);
        eval_at(idle, b.start + 0.5 * (b.duration + d.blink_interval_min), v, U_COUNT);
        assert_float_exact(v[U_AU45], 0.0f);
        eval_at(idle, b.start - 1e-6, v, U_COUNT);
        assert_float_exact(v[U_AU45], 0.0f);
    }
    /* Between blinks: sampling the span, AU45 is nonzero exactly inside the blinks. */
    for (int k = 0; k < 60000; k++) {
        double t = k * 0.01;
        eval_at(idle, t, v, U_COUNT);
        int inside = 0;
        for (uint32_t i = 0; i < n; i++) {
            fm_idle_blink b = blink_of(idle, i);
            double local = t - b.start;
            if (local < 0.0)
                local += d.duration;
            inside |= local > 0.0 && local < b.duration;
        }
        if (!inside)
            assert_float_exact(v[U_AU45], 0.0f);
        else
            assert_above(v[U_AU45], 0.0f);
    }
    assert_int_equal(fm_idle_get_blink(idle, n, &(fm_idle_blink){0}), FM_ERR_INDEX_RANGE);
    assert_int_equal(fm_idle_get_blink(idle, 0, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_get_blink(NULL, 0, &(fm_idle_blink){0}), FM_ERR_INVALID_ARG);
    fm_idle_destroy(idle);
    close_small(&s);
}

/* ---- the wrap ------------------------------------------------------------------------------ */

static void the_motion_repeats_seamlessly_past_the_duration(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    static const double durations[] = {600.0, 23.0, 61.7};
    for (size_t j = 0; j < COUNT_OF(durations); j++)
        for (uint32_t seed = 0; seed < 20; seed++) {
            fm_idle_desc d = seeded(seed);
            d.duration = durations[j];
            fm_idle *idle = make_idle(s.rig, &d);
            float before[U_COUNT], at0[U_COUNT], shifted[U_COUNT];
            /* Across the wrap within the steepest slope times 1e-6 s: a blink's closing,
             * 1.5 / (0.1 / 3) per second, 4.5e-5; the default duration is exact in a double,
             * so t - D is computed exactly. */
            eval_at(idle, d.duration - 1e-6, before, U_COUNT);
            eval_at(idle, 0.0, at0, U_COUNT);
            for (int u = 0; u < U_COUNT; u++)
                assert_near(before[u], at0[u], 1e-4);
            /* A time and the same time a duration later or earlier agree (the wrap is
             * exact up to the rounding of t + D: 1e-13 s). */
            for (int k = 0; k < 50; k++) {
                double t = k * d.duration / 50.0 + 0.013;
                eval_at(idle, t, at0, U_COUNT);
                eval_at(idle, t + 3.0 * d.duration, shifted, U_COUNT);
                for (int u = 0; u < U_COUNT; u++)
                    assert_near(shifted[u], at0[u], 1e-6);
                eval_at(idle, t - 2.0 * d.duration, shifted, U_COUNT);
                for (int u = 0; u < U_COUNT; u++)
                    assert_near(shifted[u], at0[u], 1e-6);
            }
            fm_idle_destroy(idle);
        }
    close_small(&s);
}

/* ---- ranges -------------------------------------------------------------------------------- */

/* Samples the whole span at dt: every value in [0, 1] and within its unit's amplitude, the
 * gaze within its disc, the unit the generator does not drive at 0; and each motion moves
 * (its largest value is at least 80% of its amplitude). */
static void check_ranges(const fm_rig *rig, const fm_idle_desc *d)
{
    fm_idle *idle = make_idle(rig, d);
    float v[U_COUNT], top[U_COUNT] = {0};
    for (double t = 0.0; t < d->duration; t += 0.005) {
        eval_at(idle, t, v, U_COUNT);
        for (int u = 0; u < U_COUNT; u++) {
            assert_between(v[u], -1e-30, 1.0 + 1e-7);
            top[u] = v[u] > top[u] ? v[u] : top[u];
        }
        assert_float_exact(v[U_OTHER], 0.0f);
        assert_at_most(v[U_AU1], d->brow_amplitude);
        assert_at_most(v[U_AU2], d->brow_amplitude);
        assert_at_most(v[U_AU26], d->breath_amplitude);
        double x = (double)v[U_AU61] - v[U_AU62], y = (double)v[U_AU63] - v[U_AU64];
        assert_true(v[U_AU61] == 0.0f || v[U_AU62] == 0.0f);
        assert_true(v[U_AU63] == 0.0f || v[U_AU64] == 0.0f);
        assert_at_most(sqrt(x * x + y * y), d->gaze_range * (1.0 + 1e-6));
    }
    /* A full blink's peak lasts a few ms above 0.95: one of about 80 is sampled there. */
    assert_above(top[U_AU45], 0.95);
    assert_above(top[U_AU1], 0.8 * d->brow_amplitude);
    assert_above(top[U_AU2], 0.8 * d->brow_amplitude);
    assert_above(top[U_AU26], 0.8 * d->breath_amplitude);
    /* The gaze: fixations spread over the disc (biased towards the centre) reach beyond half
     * its radius in each direction in 600 s. */
    for (int u = U_AU61; u <= U_AU64; u++)
        assert_above(top[u], 0.5 * d->gaze_range);
    fm_idle_destroy(idle);
}

static void every_value_stays_within_its_units_amplitude(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(5);
    check_ranges(s.rig, &d);
    d.seed = 99;
    d.gaze_range = 1.0f;
    d.brow_amplitude = 1.0f;
    d.breath_amplitude = 1.0f;
    d.breath_period = 2.0f;
    check_ranges(s.rig, &d);
    close_small(&s);
}

/* ---- gaze, brows, breath ------------------------------------------------------------------- */

static void gaze_holds_fixations_joined_by_short_saccades(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(11);
    fm_idle *idle = make_idle(s.rig, &d);
    uint32_t fixations = info_of(idle).fixation_count;
    assert_true(fixations >= 600 / 2.5 && fixations <= 600 / 0.3);
    /* Sampled every 2 ms around the circle, the gaze changes in stretches (saccades) of at
     * most 40 ms (20 samples, 21 with the sampling's offset), separated by stretches where it
     * holds still for at least 0.3 - 0.04 s less a sample; there are as many saccades as
     * fixations. moved[i]: sample i differs from sample i - 1 (around the circle). */
    enum { N = 300000 };
    const double dt = 600.0 / N;
    unsigned char *moved = malloc(N);
    assert_non_null(moved);
    float v[U_COUNT], prev[U_COUNT];
    eval_at(idle, (N - 1) * dt, prev, U_COUNT);
    for (int i = 0; i < N; i++) {
        eval_at(idle, i * dt, v, U_COUNT);
        moved[i] = memcmp(&v[U_AU61], &prev[U_AU61], 4 * sizeof(float)) != 0;
        memcpy(prev, v, sizeof v);
    }
    /* Walk the circle from the first still sample after a moving one: runs then come whole. */
    int s0 = 0;
    while (s0 < N && !(moved[(s0 + N - 1) % N] && !moved[s0]))
        s0++;
    assert_true(s0 < N);
    uint32_t saccades = 0;
    int run = 0;
    for (int j = 0; j < N; j++) {
        int i = (s0 + j) % N, next = (i + 1) % N;
        run++;
        if (moved[next] != moved[i] || j == N - 1) {
            if (moved[i]) {
                assert_true(run <= 21);
                saccades++;
            } else {
                assert_true(run * dt >= 0.3 - 0.04 - dt - 1e-9);
            }
            run = 0;
        }
    }
    free(moved);
    assert_int_equal(saccades, fixations);
    fm_idle_destroy(idle);
    close_small(&s);
}

static void brows_drift_slowly(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(8);
    fm_idle *idle = make_idle(s.rig, &d);
    float v[U_COUNT], prev[U_COUNT];
    eval_at(idle, 0.0, prev, U_COUNT);
    double lo = 1.0, hi = 0.0;
    /* A wave of period P changes by at most 3 / P of its height per second (a smoothstep of
     * slope 1.5 over half a period); the shortest period is about 3 s. */
    const double step = 0.01, most = d.brow_amplitude * 3.0 / 3.0 * step * 1.01;
    for (int k = 1; k < 60000; k++) {
        eval_at(idle, k * step, v, U_COUNT);
        assert_at_most(fabs(v[U_AU1] - prev[U_AU1]), most);
        assert_at_most(fabs(v[U_AU2] - prev[U_AU2]), most);
        lo = v[U_AU1] < lo ? v[U_AU1] : lo;
        hi = v[U_AU1] > hi ? v[U_AU1] : hi;
        memcpy(prev, v, sizeof v);
    }
    assert_above(hi - lo, 0.5 * d.brow_amplitude);
    fm_idle_destroy(idle);
    close_small(&s);
}

static void breaths_come_at_the_period_jittered(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle_desc d = seeded(21);
    fm_idle *idle = make_idle(s.rig, &d);
    /* The breath returns to 0 between breaths: its minima (below 2% of the amplitude) come
     * between 0.85 and 1.15 periods apart, less or more a sample of 10 ms either side. */
    enum { N = 60000 };
    const double dt = 600.0 / N;
    float v[U_COUNT];
    float a, b, c;
    eval_at(idle, -dt, v, U_COUNT);
    a = v[U_AU26];
    eval_at(idle, 0.0, v, U_COUNT);
    b = v[U_AU26];
    double last = -1.0, first = -1.0;
    uint32_t breaths = 0;
    for (int i = 1; i <= N; i++) {
        eval_at(idle, i * dt, v, U_COUNT);
        c = v[U_AU26];
        if (b <= a && b < c && b < 0.02f * d.breath_amplitude) {
            double t = (i - 1) * dt;
            if (last >= 0.0)
                assert_between(t - last, 0.85 * 4.5 - 2 * dt, 1.15 * 4.5 + 2 * dt);
            else
                first = t;
            last = t;
            breaths++;
        }
        a = b;
        b = c;
    }
    assert_between(first + 600.0 - last, 0.85 * 4.5 - 2 * dt, 1.15 * 4.5 + 2 * dt);
    assert_between(breaths, 600.0 / (1.15 * 4.5) - 1, 600.0 / (0.85 * 4.5) + 1);
    fm_idle_destroy(idle);
    close_small(&s);
}

/* ---- which units ---------------------------------------------------------------------------- */

static void units_the_rig_lacks_are_skipped(void **state)
{
    (void)state;
    small_rig full, sided, none;
    open_small(&full, all_units, U_COUNT);
    static const char *const sided_units[] = {"AU45R", "AU61", "AU45L"};
    open_small(&sided, sided_units, 3);
    static const char *const no_units[] = {"other"};
    open_small(&none, no_units, 1);
    fm_idle_desc d = seeded(77);
    fm_idle *a = make_idle(full.rig, &d), *b = make_idle(sided.rig, &d),
            *c = make_idle(none.rig, &d);
    /* The schedule depends on the descriptor only. */
    assert_int_equal(info_of(a).blink_count, info_of(b).blink_count);
    assert_int_equal(info_of(a).blink_count, info_of(c).blink_count);
    assert_ptr_equal(info_of(b).rig, sided.rig);
    float va[U_COUNT], vb[3], vc[1];
    for (int k = 0; k < 6000; k++) {
        double t = k * 0.1;
        eval_at(a, t, va, U_COUNT);
        eval_at(b, t, vb, 3);
        eval_at(c, t, vc, 1);
        /* Without AU45 the blink goes to both sided forms. */
        assert_float_exact(vb[0], va[U_AU45]);
        assert_float_exact(vb[2], va[U_AU45]);
        assert_float_exact(vb[1], va[U_AU61]);
        assert_float_exact(vc[0], 0.0f);
    }
    fm_idle_destroy(a);
    fm_idle_destroy(b);
    fm_idle_destroy(c);
    close_small(&full);
    close_small(&sided);
    close_small(&none);
}

static void each_flag_removes_its_motion_and_nothing_else(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    static const struct {
        uint32_t flag;
        int first, last; /* the units it silences */
    } rows[] = {
        {FM_IDLE_NO_BLINKS, U_AU45, U_AU45},
        {FM_IDLE_NO_GAZE, U_AU61, U_AU64},
        {FM_IDLE_NO_BROWS, U_AU1, U_AU2},
        {FM_IDLE_NO_BREATH, U_AU26, U_AU26},
    };
    fm_idle_desc d = seeded(3);
    fm_idle *all = make_idle(s.rig, &d);
    for (size_t r = 0; r < COUNT_OF(rows); r++) {
        d.flags = rows[r].flag;
        fm_idle *idle = make_idle(s.rig, &d);
        float v[U_COUNT], w[U_COUNT];
        for (int k = 0; k < 3000; k++) {
            double t = k * 0.2 + 0.01;
            eval_at(idle, t, v, U_COUNT);
            eval_at(all, t, w, U_COUNT);
            for (int u = 0; u < U_COUNT; u++)
                if (u >= rows[r].first && u <= rows[r].last)
                    assert_float_exact(v[u], 0.0f);
                else
                    assert_int_equal(fm_test_bits(v[u]), fm_test_bits(w[u]));
        }
        if (rows[r].flag == FM_IDLE_NO_BLINKS)
            assert_int_equal(info_of(idle).blink_count, 0);
        if (rows[r].flag == FM_IDLE_NO_GAZE)
            assert_int_equal(info_of(idle).fixation_count, 0);
        fm_idle_destroy(idle);
    }
    d.flags = FM_IDLE_NO_BLINKS | FM_IDLE_NO_GAZE | FM_IDLE_NO_BROWS | FM_IDLE_NO_BREATH;
    fm_idle *idle = make_idle(s.rig, &d);
    float v[U_COUNT], zero[U_COUNT] = {0};
    eval_at(idle, 12.5, v, U_COUNT);
    assert_memory_equal(v, zero, sizeof v);
    fm_idle_destroy(idle);
    fm_idle_destroy(all);
    close_small(&s);
}

/* ---- errors -------------------------------------------------------------------------------- */

enum {
    F_NONE,
    F_STRUCT_SIZE,
    F_FLAGS,
    F_RESERVED,
    F_IMIN,
    F_IMAX,
    F_DMIN,
    F_DMAX,
    F_SHARE,
    F_GAZE,
    F_BROW,
    F_BREATH_AMP,
    F_BREATH_PERIOD,
    F_DURATION
};

static void set_field(fm_idle_desc *d, int field, double v)
{
    switch (field) {
    case F_STRUCT_SIZE: d->struct_size = (uint32_t)v; break;
    case F_FLAGS: d->flags = (uint32_t)v; break;
    case F_RESERVED: d->reserved = (uint32_t)v; break;
    case F_IMIN: d->blink_interval_min = (float)v; break;
    case F_IMAX: d->blink_interval_max = (float)v; break;
    case F_DMIN: d->blink_duration_min = (float)v; break;
    case F_DMAX: d->blink_duration_max = (float)v; break;
    case F_SHARE: d->half_blink_share = (float)v; break;
    case F_GAZE: d->gaze_range = (float)v; break;
    case F_BROW: d->brow_amplitude = (float)v; break;
    case F_BREATH_AMP: d->breath_amplitude = (float)v; break;
    case F_BREATH_PERIOD: d->breath_period = (float)v; break;
    case F_DURATION: d->duration = v; break;
    default: break;
    }
}

static void every_bad_descriptor_is_refused_by_name(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    const double nan = NAN, inf = INFINITY;
    static const struct {
        int field[3];
        double value[3];
        fm_result code;
        const char *message; /* its start */
    } rows[] = {
        {{F_STRUCT_SIZE}, {2}, FM_ERR_INVALID_ARG, "fm_idle_create: desc->struct_size"},
        {{F_FLAGS}, {16}, FM_ERR_INVALID_ARG, "fm_idle_create: desc->flags"},
        {{F_RESERVED}, {1}, FM_ERR_INVALID_ARG, "fm_idle_create: desc->reserved"},
        {{F_IMIN}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->blink_interval_min"},
        {{F_IMAX}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->blink_interval_max"},
        {{F_DMIN}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->blink_duration_min"},
        {{F_DMAX}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->blink_duration_max"},
        {{F_SHARE}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->half_blink_share"},
        {{F_GAZE}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->gaze_range"},
        {{F_BROW}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->brow_amplitude"},
        {{F_BREATH_AMP}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->breath_amplitude"},
        {{F_BREATH_PERIOD}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->breath_period"},
        {{F_DURATION}, {0}, FM_ERR_NOT_FINITE, "fm_idle_create: desc->duration"},
        {{F_DMIN}, {0}, FM_ERR_RANGE, "fm_idle_create: desc->blink_duration_min"},
        {{F_DMIN}, {-0.1}, FM_ERR_RANGE, "fm_idle_create: desc->blink_duration_min"},
        {{F_DMIN}, {0.5}, FM_ERR_RANGE, "fm_idle_create: desc->blink_duration_min"},
        {{F_IMIN}, {0.3}, FM_ERR_RANGE, "fm_idle_create: desc->blink_interval_min"},
        {{F_IMIN}, {11}, FM_ERR_RANGE, "fm_idle_create: desc->blink_interval_min"},
        {{F_SHARE}, {-0.01}, FM_ERR_RANGE, "fm_idle_create: desc->half_blink_share"},
        {{F_SHARE}, {1.01}, FM_ERR_RANGE, "fm_idle_create: desc->half_blink_share"},
        {{F_GAZE}, {-0.1}, FM_ERR_RANGE, "fm_idle_create: desc->gaze_range"},
        {{F_GAZE}, {1.5}, FM_ERR_RANGE, "fm_idle_create: desc->gaze_range"},
        {{F_BROW}, {2}, FM_ERR_RANGE, "fm_idle_create: desc->brow_amplitude"},
        {{F_BREATH_AMP}, {-1}, FM_ERR_RANGE, "fm_idle_create: desc->breath_amplitude"},
        {{F_DURATION}, {0}, FM_ERR_RANGE, "fm_idle_create: desc->duration"},
        {{F_DURATION}, {-5}, FM_ERR_RANGE, "fm_idle_create: desc->duration"},
        {{F_DURATION}, {86400.5}, FM_ERR_RANGE, "fm_idle_create: desc->duration"},
        {{F_DURATION}, {19.9}, FM_ERR_RANGE, "fm_idle_create: desc->duration"}, /* < 2 * 10 */
        /* Gaps of exactly 3 s cannot make 20 s. */
        {{F_IMIN, F_IMAX, F_DURATION}, {3, 3, 20}, FM_ERR_RANGE, "fm_idle_create: desc->duration"},
        /* 600 s / 0.5 ms: more blinks than a schedule holds (2^20). */
        {{F_DMIN, F_DMAX, F_IMIN},
         {0.0005, 0.0005, 0.0005},
         FM_ERR_RANGE,
         "fm_idle_create: desc->blink_interval_min"},
        {{F_BREATH_PERIOD}, {0}, FM_ERR_RANGE, "fm_idle_create: desc->breath_period"},
        {{F_BREATH_PERIOD}, {-2}, FM_ERR_RANGE, "fm_idle_create: desc->breath_period"},
        {{F_BREATH_PERIOD}, {601}, FM_ERR_RANGE, "fm_idle_create: desc->breath_period"},
        {{F_BREATH_PERIOD, F_DURATION},
         {1e-4, 86400},
         FM_ERR_RANGE,
         "fm_idle_create: desc->breath_period"},
    };
    for (size_t r = 0; r < COUNT_OF(rows); r++) {
        fm_idle_desc d = seeded(1);
        for (int k = 0; k < 3 && rows[r].field[k] != F_NONE; k++) {
            double v = rows[r].value[k];
            /* The NOT_FINITE rows alternate NaN and infinity. */
            if (rows[r].code == FM_ERR_NOT_FINITE)
                v = r % 2 ? nan : -inf;
            set_field(&d, rows[r].field[k], v);
        }
        fm_idle *idle = (fm_idle *)(uintptr_t)0x1;
        fm_error err;
        memset(&err, 0, sizeof err);
        fm_result got = fm_idle_create(s.rig, &d, &idle, &err);
        if (got != rows[r].code ||
            strncmp(err.message, rows[r].message, strlen(rows[r].message)) != 0)
            fail_msg("row %u: got %d \"%s\", expected %d \"%s...\"", (unsigned)r, (int)got,
                     err.message, (int)rows[r].code, rows[r].message);
        assert_int_equal(err.code, rows[r].code);
        assert_null(idle);
    }
    /* NULL arguments; a NULL descriptor takes the defaults. */
    fm_idle *idle = (fm_idle *)(uintptr_t)0x1;
    fm_error err;
    assert_int_equal(fm_idle_create(NULL, NULL, &idle, &err), FM_ERR_INVALID_ARG);
    assert_null(idle);
    assert_int_equal(strncmp(err.message, "fm_idle_create: ", 16), 0);
    assert_int_equal(fm_idle_create(s.rig, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_create(s.rig, NULL, &idle, NULL), FM_OK);
    assert_float_exact(info_of(idle).duration, 600.0);
    fm_idle_destroy(idle);
    fm_idle_destroy(NULL);
    fm_idle_desc_default(NULL);
    close_small(&s);
}

static void evaluate_errors_write_nothing(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    fm_idle *idle = make_idle(s.rig, NULL);
    float v[U_COUNT + 1], sentinel[U_COUNT + 1];
    for (int u = 0; u <= U_COUNT; u++)
        sentinel[u] = -7.0f;
    memcpy(v, sentinel, sizeof v);
    assert_int_equal(fm_idle_evaluate(NULL, 1.0, v, U_COUNT), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_evaluate(idle, 1.0, NULL, U_COUNT), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_evaluate(idle, 1.0, v, U_COUNT - 1), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_evaluate(idle, 1.0, v, U_COUNT + 1), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_evaluate(idle, 1.0, v, 0), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_evaluate(idle, NAN, v, U_COUNT), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_idle_evaluate(idle, INFINITY, v, U_COUNT), FM_ERR_NOT_FINITE);
    assert_int_equal(fm_idle_evaluate(idle, -INFINITY, v, U_COUNT), FM_ERR_NOT_FINITE);
    assert_memory_equal(v, sentinel, sizeof v);
    /* Very large and very negative times are finite: they wrap. */
    assert_int_equal(fm_idle_evaluate(idle, 1e300, v, U_COUNT), FM_OK);
    assert_int_equal(fm_idle_evaluate(idle, -1e300, v, U_COUNT), FM_OK);
    assert_int_equal(fm_idle_evaluate(idle, -1e-300, v, U_COUNT), FM_OK);
    /* Info: NULL arguments and a struct_size under 4. */
    fm_idle_info info;
    memset(&info, 0, sizeof info);
    assert_int_equal(fm_idle_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_get_info(idle, NULL), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_idle_get_info(idle, &info), FM_ERR_INVALID_ARG);
    fm_idle_destroy(idle);
    close_small(&s);
}

/* ---- allocation ---------------------------------------------------------------------------- */

static fm_result make_idle_with(void *ctx, const fm_allocator *allocator, void **made,
                                fm_error *err)
{
    fm_idle_desc d = seeded(9);
    d.allocator = allocator;
    fm_idle *idle = *made;
    fm_result r = fm_idle_create(ctx, &d, &idle, err);
    *made = idle;
    return r;
}

static void create_fails_cleanly_when_any_allocation_fails(void **state)
{
    (void)state;
    small_rig s;
    open_small(&s, all_units, U_COUNT);
    static const int modes[] = {FM_TEST_FAIL_ONCE, FM_TEST_FAIL_FROM};
    for (size_t m = 0; m < COUNT_OF(modes); m++) {
        fm_test_alloc ta;
        fm_error err;
        void *made;
        long n = fm_test_fail_each_allocation_mode(&ta, modes[m], 10, make_idle_with, s.rig, &made,
                                                   &err);
        assert_true(n > 1);
        assert_int_equal(ta.live_blocks, 1); /* one block per generator */
        /* The generator made through the counting allocator gives the same values. */
        fm_idle_desc d = seeded(9);
        fm_idle *plain = make_idle(s.rig, &d);
        float a[U_COUNT], b[U_COUNT];
        for (int k = 0; k < 100; k++) {
            eval_at(made, k * 1.7, a, U_COUNT);
            eval_at(plain, k * 1.7, b, U_COUNT);
            assert_memory_equal(a, b, sizeof a);
        }
        fm_idle_destroy(plain);
        fm_idle_destroy(made);
        assert_int_equal(ta.live_blocks, 0);
        assert_int_equal(ta.live_bytes, 0);
    }
    close_small(&s);
}

/* ---- on the default rig -------------------------------------------------------------------- */

/* The default rig's activations from idle motion alone, 60 s at 30 frames a second, through a
 * face's action unit input: every muscle's sum of unit value times channel weight (computed
 * here, before any clamp) lies within its range, so the face's clamp does not act, but for one
 * known case: a blink while the eyes look down, where the upper lid's share of the gaze (the
 * lid follows the eye) comes on top of a closed lid; without the gaze units' part the sum is
 * within range there too. The face's activations are the sums clamped. */
static void a_face_fed_only_idle_motion_stays_within_its_muscle_ranges(void **state)
{
    (void)state;
    fm_rig *rig = fm_test_default_rig(0, FM_COMBINE_ADDITIVE);
    fm_rig_info ri = fm_test_rig_info(rig);
    uint32_t units = ri.action_unit_count, muscles = ri.muscle_count;
    float *lo = malloc(muscles * sizeof(float)), *hi = malloc(muscles * sizeof(float));
    float *values = malloc(units * sizeof(float)), *act = malloc(muscles * sizeof(float));
    double *sum = malloc(muscles * sizeof(double)), *gaze = malloc(muscles * sizeof(double));
    assert_true(lo && hi && values && act && sum && gaze);
    for (uint32_t m = 0; m < muscles; m++) {
        fm_muscle_desc md;
        fm_muscle_desc_default(&md, FM_MUSCLE_LINEAR);
        assert_int_equal(fm_muscles_get_muscle(ri.muscles, m, &md, NULL), FM_OK);
        lo[m] = md.min_activation;
        hi[m] = md.max_activation;
    }
    fm_face *face = fm_test_face(rig, NULL, NULL);
    fm_idle_desc d = seeded(2024);
    fm_idle *idle = make_idle(rig, &d);
    uint32_t au45;
    assert_int_equal(fm_rig_find_action_unit(rig, "AU45", &au45), FM_OK);
    float top45 = 0.0f;
    for (int frame = 0; frame < 60 * 30; frame++) {
        eval_at(idle, frame / 30.0, values, units);
        top45 = values[au45] > top45 ? values[au45] : top45;
        fm_error err;
        assert_int_equal(fm_face_set_action_units(face, values, units, &err), FM_OK);
        assert_int_equal(fm_face_get_activations(face, act, muscles), FM_OK);
        memset(sum, 0, muscles * sizeof(double));
        memset(gaze, 0, muscles * sizeof(double));
        for (uint32_t u = 0; u < units; u++) {
            if (values[u] == 0.0f)
                continue;
            fm_action_unit_desc ud;
            fm_action_unit_desc_default(&ud);
            assert_int_equal(fm_rig_get_action_unit(rig, u, &ud), FM_OK);
            int is_gaze = ud.number >= 61 && ud.number <= 64;
            for (uint32_t c = 0; c < ud.channel_count; c++) {
                uint32_t m;
                assert_int_equal(fm_muscles_find(ri.muscles, ud.muscles[c], &m), FM_OK);
                sum[m] += (double)values[u] * ud.weights[c];
                if (is_gaze)
                    gaze[m] += (double)values[u] * ud.weights[c];
            }
        }
        for (uint32_t m = 0; m < muscles; m++) {
            double within =
                sum[m] >= lo[m] - 1e-6 && sum[m] <= hi[m] + 1e-6 ? sum[m] : sum[m] - gaze[m];
            assert_between(within, lo[m] - 1e-6, hi[m] + 1e-6);
            double clamped = sum[m] < lo[m] ? lo[m] : (sum[m] > hi[m] ? hi[m] : sum[m]);
            assert_near(act[m], clamped, 1e-6);
        }
    }
    /* At least one full blink fell in the minute (intervals are at most 10 s). */
    assert_above(top45, 0.3);
    fm_idle_destroy(idle);
    fm_face_destroy(face);
    fm_rig_destroy(rig);
    free(lo);
    free(hi);
    free(values);
    free(act);
    free(sum);
    free(gaze);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(same_seed_gives_the_same_bits_and_another_seed_other_values),
        cmocka_unit_test(the_values_are_the_same_bits_on_every_machine),
        cmocka_unit_test(blinks_fall_in_the_stated_ranges),
        cmocka_unit_test(blink_values_follow_the_blink_list),
        cmocka_unit_test(the_motion_repeats_seamlessly_past_the_duration),
        cmocka_unit_test(every_value_stays_within_its_units_amplitude),
        cmocka_unit_test(gaze_holds_fixations_joined_by_short_saccades),
        cmocka_unit_test(brows_drift_slowly),
        cmocka_unit_test(breaths_come_at_the_period_jittered),
        cmocka_unit_test(units_the_rig_lacks_are_skipped),
        cmocka_unit_test(each_flag_removes_its_motion_and_nothing_else),
        cmocka_unit_test(every_bad_descriptor_is_refused_by_name),
        cmocka_unit_test(evaluate_errors_write_nothing),
        cmocka_unit_test(create_fails_cleanly_when_any_allocation_fails),
        cmocka_unit_test(a_face_fed_only_idle_motion_stays_within_its_muscle_ranges),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
