/* WAV audio (lib/io/audio.c, lib/io/resample.c): every sample format read to the value its
 * encoding defines, channels averaged, chunks walked as RIFF lays them out, resampling that
 * keeps a tone's frequency, phase and amplitude and removes what would alias, a message at the
 * right byte for every malformed field, files, allocation failures and bad arguments. Every
 * WAV is built byte by byte here. */
#include "fm_test.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

#include "resample.h"

/* ---- building WAV bytes -------------------------------------------------------------------- */

typedef struct wav {
    unsigned char *b;
    size_t n, cap;
} wav;

static void put(wav *w, const void *p, size_t n)
{
    if (w->n + n > w->cap) {
        w->cap = (w->n + n) * 2 + 64;
        w->b = realloc(w->b, w->cap);
        assert_non_null(w->b);
    }
    memcpy(w->b + w->n, p, n);
    w->n += n;
}
static void put8(wav *w, uint32_t v)
{
    unsigned char c = (unsigned char)v;
    put(w, &c, 1);
}
static void put16(wav *w, uint32_t v)
{
    put8(w, v & 0xff);
    put8(w, v >> 8 & 0xff);
}
static void put24(wav *w, int32_t v)
{
    uint32_t u = (uint32_t)v;
    put8(w, u & 0xff);
    put8(w, u >> 8 & 0xff);
    put8(w, u >> 16 & 0xff);
}
static void put32(wav *w, uint32_t v)
{
    put16(w, v & 0xffff);
    put16(w, v >> 16);
}
static void put_f32(wav *w, float f)
{
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    put32(w, u);
}
static void put_f64(wav *w, double d)
{
    uint64_t u;
    memcpy(&u, &d, sizeof u);
    put32(w, (uint32_t)u);
    put32(w, (uint32_t)(u >> 32));
}
static void set32(wav *w, size_t at, uint32_t v)
{
    for (int i = 0; i < 4; i++)
        w->b[at + i] = (unsigned char)(v >> (8 * i));
}

/* "RIFF" <size> "WAVE"; riff_end patches the size. */
static void riff_begin(wav *w)
{
    memset(w, 0, sizeof *w);
    put(w, "RIFF", 4);
    put32(w, 0);
    put(w, "WAVE", 4);
}
static void riff_end(wav *w) { set32(w, 4, (uint32_t)(w->n - 8)); }

/* A 16-byte fmt chunk (at byte 12 when first: body at 20, channels 22, rate 24, block align
 * 32, bits 34) with the block align and byte rate a correct file has. */
static void fmt_chunk(wav *w, uint32_t tag, uint32_t channels, uint32_t rate, uint32_t bits)
{
    put(w, "fmt ", 4);
    put32(w, 16);
    put16(w, tag);
    put16(w, channels);
    put32(w, rate);
    put32(w, rate * channels * bits / 8);
    put16(w, channels * bits / 8);
    put16(w, bits);
}

/* A 40-byte WAVE_FORMAT_EXTENSIBLE fmt chunk with sub-format `code` (sub-format GUID at 44). */
static void fmt_extensible(wav *w, uint32_t code, uint32_t channels, uint32_t rate, uint32_t bits)
{
    static const unsigned char tail[14] = {0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80,
                                           0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B, 0x71};
    put(w, "fmt ", 4);
    put32(w, 40);
    put16(w, 0xFFFE);
    put16(w, channels);
    put32(w, rate);
    put32(w, rate * channels * bits / 8);
    put16(w, channels * bits / 8);
    put16(w, bits);
    put16(w, 22);   /* cbSize */
    put16(w, bits); /* valid bits */
    put32(w, channels == 2 ? 3u : 4u);
    put16(w, code);
    put(w, tail, sizeof tail);
}

/* A chunk header; returns the offset of its size field. */
static size_t chunk_begin(wav *w, const char *id, uint32_t size)
{
    put(w, id, 4);
    size_t at = w->n;
    put32(w, size);
    return at;
}

static void wav_free(wav *w)
{
    free(w->b);
    memset(w, 0, sizeof *w);
}

/* ---- reading ------------------------------------------------------------------------------- */

static fm_audio_info info_of(const fm_audio *audio)
{
    fm_audio_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(fm_audio_get_info(audio, &info), FM_OK);
    return info;
}

/* The audio of w at `rate` (0: the file's); fails the test with the library's message. */
static fm_audio *parse_ok(const wav *w, uint32_t rate)
{
    fm_audio_desc d;
    fm_audio_desc_default(&d);
    d.sample_rate = rate;
    fm_audio *audio = NULL;
    fm_error err;
    fm_result r = fm_audio_parse(w->b, w->n, "t.wav", &d, &audio, &err);
    if (r != FM_OK)
        fail_msg("fm_audio_parse: %s", err.message);
    assert_int_equal(err.code, FM_OK);
    assert_non_null(audio);
    return audio;
}

/* The samples of w read at the file's rate must be want[0..n) exactly (each is the sample's
 * value computed in double and rounded once to float, as the encoding defines it). */
static void expect_samples(const wav *w, const float *want, uint32_t n)
{
    fm_audio *audio = parse_ok(w, 0);
    fm_audio_info info = info_of(audio);
    assert_int_equal(info.sample_count, n);
    for (uint32_t i = 0; i < n; i++)
        assert_float_exact(info.samples[i], want[i]);
    fm_audio_destroy(audio);
}

static void pcm16_mono_reads_each_sample_as_its_value_over_32768(void **state)
{
    (void)state;
    static const int16_t v[] = {0, 1, -1, 32767, -32768, 16384, -12345};
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 22050, 16);
    chunk_begin(&w, "data", (uint32_t)sizeof v);
    float want[COUNT_OF(v)];
    for (size_t i = 0; i < COUNT_OF(v); i++) {
        put16(&w, (uint16_t)v[i]);
        want[i] = (float)(v[i] / 32768.0);
    }
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(v));
    fm_audio *audio = parse_ok(&w, 0);
    fm_audio_info info = info_of(audio);
    assert_int_equal(info.sample_rate, 22050);
    assert_int_equal(info.source_rate, 22050);
    assert_int_equal(info.source_channels, 1);
    assert_int_equal(info.source_bits, 16);
    assert_int_equal(info.source_encoding, FM_AUDIO_PCM);
    assert_int_equal(info.reserved, 0);
    assert_float_exact(info.duration, 7.0 / 22050.0);
    fm_audio_destroy(audio);
    wav_free(&w);
}

static void pcm8_is_unsigned_with_silence_at_128(void **state)
{
    (void)state;
    static const uint8_t v[] = {128, 0, 255, 64, 129};
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 8000, 8);
    chunk_begin(&w, "data", (uint32_t)sizeof v);
    float want[COUNT_OF(v)];
    for (size_t i = 0; i < COUNT_OF(v); i++) {
        put8(&w, v[i]);
        want[i] = (float)((v[i] - 128) / 128.0);
    }
    /* 5 bytes: an odd data chunk, with its pad byte. */
    put8(&w, 0);
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(v));
    wav_free(&w);
}

static void pcm24_is_signed_three_bytes_over_2_to_the_23(void **state)
{
    (void)state;
    static const int32_t v[] = {0, 8388607, -8388608, 1, -1, 0x123456, -0x654321};
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 48000, 24);
    chunk_begin(&w, "data", (uint32_t)(3 * COUNT_OF(v)));
    float want[COUNT_OF(v)];
    for (size_t i = 0; i < COUNT_OF(v); i++) {
        put24(&w, v[i]);
        want[i] = (float)(v[i] / 8388608.0);
    }
    put8(&w, 0); /* pad: 21 bytes */
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(v));
    fm_audio *audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_bits, 24);
    fm_audio_destroy(audio);
    wav_free(&w);
}

static void pcm32_is_signed_over_2_to_the_31(void **state)
{
    (void)state;
    static const int32_t v[] = {0, INT32_MAX, INT32_MIN, 1 << 16, -5, 123456789};
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 44100, 32);
    chunk_begin(&w, "data", (uint32_t)(4 * COUNT_OF(v)));
    float want[COUNT_OF(v)];
    for (size_t i = 0; i < COUNT_OF(v); i++) {
        put32(&w, (uint32_t)v[i]);
        want[i] = (float)(v[i] / 2147483648.0);
    }
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(v));
    wav_free(&w);
}

static void float32_and_float64_are_read_as_stored(void **state)
{
    (void)state;
    static const float f[] = {0.5f, -1.5f, 1e-3f, 2.0f, -0.0f, 1e-40f};
    static const double d[] = {0.25, -0.125, 3.0, 1e-10, 0.1};
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 3, 1, 16000, 32);
    chunk_begin(&w, "data", (uint32_t)sizeof f);
    for (size_t i = 0; i < COUNT_OF(f); i++)
        put_f32(&w, f[i]);
    riff_end(&w);
    expect_samples(&w, f, COUNT_OF(f));
    fm_audio *audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_encoding, FM_AUDIO_FLOAT);
    assert_int_equal(info_of(audio).source_bits, 32);
    fm_audio_destroy(audio);
    wav_free(&w);

    riff_begin(&w);
    fmt_chunk(&w, 3, 1, 16000, 64);
    chunk_begin(&w, "data", (uint32_t)sizeof d);
    float want[COUNT_OF(d)];
    for (size_t i = 0; i < COUNT_OF(d); i++) {
        put_f64(&w, d[i]);
        want[i] = (float)d[i];
    }
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(d));
    audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_bits, 64);
    fm_audio_destroy(audio);
    wav_free(&w);
}

static void extensible_reads_its_pcm_and_float_sub_formats(void **state)
{
    (void)state;
    static const int16_t v[] = {100, -200, 32767, -32768};
    wav w;
    riff_begin(&w);
    fmt_extensible(&w, 1, 1, 16000, 16);
    chunk_begin(&w, "data", (uint32_t)sizeof v);
    float want[COUNT_OF(v)];
    for (size_t i = 0; i < COUNT_OF(v); i++) {
        put16(&w, (uint16_t)v[i]);
        want[i] = (float)(v[i] / 32768.0);
    }
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(v));
    fm_audio *audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_encoding, FM_AUDIO_PCM);
    fm_audio_destroy(audio);
    wav_free(&w);

    static const float f[] = {0.75f, -0.25f, 1.25f};
    riff_begin(&w);
    fmt_extensible(&w, 3, 1, 16000, 32);
    chunk_begin(&w, "data", (uint32_t)sizeof f);
    for (size_t i = 0; i < COUNT_OF(f); i++)
        put_f32(&w, f[i]);
    riff_end(&w);
    expect_samples(&w, f, COUNT_OF(f));
    audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_encoding, FM_AUDIO_FLOAT);
    fm_audio_destroy(audio);
    wav_free(&w);
}

static void channels_are_averaged_into_one(void **state)
{
    (void)state;
    /* Stereo 16-bit: (left + right) / 2 / 32768. */
    static const int16_t lr[][2] = {{1000, -1000}, {32767, 32767}, {-32768, 0}, {3, 4}};
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 2, 44100, 16);
    chunk_begin(&w, "data", (uint32_t)sizeof lr);
    float want[COUNT_OF(lr)];
    for (size_t i = 0; i < COUNT_OF(lr); i++) {
        put16(&w, (uint16_t)lr[i][0]);
        put16(&w, (uint16_t)lr[i][1]);
        want[i] = (float)((lr[i][0] / 32768.0 + lr[i][1] / 32768.0) / 2.0);
    }
    riff_end(&w);
    expect_samples(&w, want, COUNT_OF(lr));
    fm_audio *audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_channels, 2);
    fm_audio_destroy(audio);
    wav_free(&w);

    /* Three float channels (values whose mean is exact in binary). */
    static const float c3[][3] = {{0.5f, 0.25f, -0.75f}, {3.0f, 0.0f, 0.0f}};
    riff_begin(&w);
    fmt_chunk(&w, 3, 3, 8000, 32);
    chunk_begin(&w, "data", (uint32_t)sizeof c3);
    for (size_t i = 0; i < COUNT_OF(c3); i++)
        for (int c = 0; c < 3; c++)
            put_f32(&w, c3[i][c]);
    riff_end(&w);
    const float want3[] = {0.0f, 1.0f};
    expect_samples(&w, want3, 2);
    wav_free(&w);
}

static void unknown_and_odd_chunks_are_skipped_with_their_pad_bytes(void **state)
{
    (void)state;
    wav w;
    riff_begin(&w);
    /* An odd unknown chunk and its pad byte before fmt. */
    chunk_begin(&w, "junk", 3);
    put(&w, "abc", 3);
    put8(&w, 0);
    /* An 18-byte fmt chunk (cbSize 0), as some writers make. */
    chunk_begin(&w, "fmt ", 18);
    put16(&w, 1);
    put16(&w, 1);
    put32(&w, 8000);
    put32(&w, 8000);
    put16(&w, 1);
    put16(&w, 8);
    put16(&w, 0);
    /* A LIST chunk of 5 bytes (pad), then a data chunk of 3 (pad), then another chunk. */
    chunk_begin(&w, "LIST", 5);
    put(&w, "INFOx", 5);
    put8(&w, 0);
    chunk_begin(&w, "data", 3);
    put8(&w, 128 + 64);
    put8(&w, 128 - 32);
    put8(&w, 255);
    put8(&w, 0);
    chunk_begin(&w, "cue ", 4);
    put32(&w, 0);
    riff_end(&w);
    const float want[] = {0.5f, -0.25f, 127.0f / 128.0f};
    expect_samples(&w, want, 3);
    wav_free(&w);

    /* The data chunk may come before fmt. */
    riff_begin(&w);
    chunk_begin(&w, "data", 2);
    put16(&w, 16384);
    fmt_chunk(&w, 1, 1, 8000, 16);
    riff_end(&w);
    const float half[] = {0.5f};
    expect_samples(&w, half, 1);
    wav_free(&w);
}

static void data_size_0_or_all_ones_is_read_to_the_end_of_the_file(void **state)
{
    (void)state;
    static const uint32_t sizes[] = {0, 0xFFFFFFFFu};
    for (size_t k = 0; k < COUNT_OF(sizes); k++) {
        wav w;
        riff_begin(&w);
        fmt_chunk(&w, 1, 1, 8000, 16);
        chunk_begin(&w, "data", sizes[k]);
        put16(&w, 8192);
        put16(&w, (uint16_t)-8192);
        put16(&w, 16384);
        put8(&w, 0x55); /* half a frame at the end: dropped */
        riff_end(&w);
        const float want[] = {0.25f, -0.25f, 0.5f};
        expect_samples(&w, want, 3);
        wav_free(&w);
    }
    /* An empty data chunk at the end of the file: an audio of no samples. */
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 8000, 16);
    chunk_begin(&w, "data", 0);
    riff_end(&w);
    fm_audio *audio = parse_ok(&w, 16000);
    fm_audio_info info = info_of(audio);
    assert_int_equal(info.sample_count, 0);
    assert_int_equal(info.sample_rate, 16000);
    assert_float_exact(info.duration, 0.0);
    fm_audio_destroy(audio);
    wav_free(&w);
}

/* ---- resampling ---------------------------------------------------------------------------- */

/* A float32 mono WAV of n samples of amp sin(2 pi freq t) at `rate`. */
static void sine_wav(wav *w, uint32_t rate, double freq, double amp, uint32_t n)
{
    riff_begin(w);
    fmt_chunk(w, 3, 1, rate, 32);
    chunk_begin(w, "data", 4 * n);
    for (uint32_t i = 0; i < n; i++)
        put_f32(w, (float)(amp * sin(2.0 * PI * freq * i / rate)));
    riff_end(w);
}

/* Least-squares fit of a sin + b cos at freq over samples [from, to) of x at rate: the
 * amplitude, the phase (0 for a sine starting at t = 0) and the largest residual. */
typedef struct sine_fit {
    double amplitude, phase, residual;
} sine_fit;
static sine_fit fit_sine(const float *x, uint32_t from, uint32_t to, uint32_t rate, double freq)
{
    double ss = 0, cc = 0, sc = 0, xs = 0, xc = 0;
    for (uint32_t i = from; i < to; i++) {
        double s = sin(2.0 * PI * freq * i / rate), c = cos(2.0 * PI * freq * i / rate);
        ss += s * s;
        cc += c * c;
        sc += s * c;
        xs += x[i] * s;
        xc += x[i] * c;
    }
    double det = ss * cc - sc * sc;
    double a = (xs * cc - xc * sc) / det, b = (xc * ss - xs * sc) / det;
    sine_fit f = {sqrt(a * a + b * b), atan2(b, a), 0.0};
    for (uint32_t i = from; i < to; i++) {
        double s = sin(2.0 * PI * freq * i / rate), c = cos(2.0 * PI * freq * i / rate);
        double r = fabs(x[i] - (a * s + b * c));
        if (r > f.residual)
            f.residual = r;
    }
    return f;
}

/* The expected count, computed in floating point: round half up of n out / in. */
static uint32_t expected_count(uint32_t n, uint32_t in, uint32_t out)
{
    return (uint32_t)floor((double)n * out / in + 0.5);
}

/* Output samples this close to either end see the input's edges (the kernel reaches 32 zero
 * crossings, 32 / 0.92 input samples at the lower rate's scale, either side). */
#define EDGE 80u

static void a_tone_resampled_keeps_its_frequency_phase_and_amplitude(void **state)
{
    (void)state;
    static const struct {
        uint32_t in, out;
    } cases[] = {{44100, 16000}, {8000, 16000}, {48000, 16000}, {22050, 44100}};
    for (size_t k = 0; k < COUNT_OF(cases); k++) {
        const uint32_t in = cases[k].in, out = cases[k].out, n = in / 2; /* half a second */
        const double amp = 0.5;
        wav w;
        sine_wav(&w, in, 1000.0, amp, n);
        fm_audio *audio = parse_ok(&w, out);
        fm_audio_info info = info_of(audio);
        assert_int_equal(info.sample_rate, out);
        assert_int_equal(info.source_rate, in);
        assert_int_equal(info.sample_count, expected_count(n, in, out));
        sine_fit f = fit_sine(info.samples, EDGE, info.sample_count - EDGE, out, 1000.0);
        double db = 20.0 * log10(f.amplitude / amp);
        print_message("%u -> %u Hz, 1 kHz: gain %+.5f dB, phase %.2e rad, residual %.1e\n", in, out,
                      db, f.phase, f.residual);
        /* The task's bound 0.1 dB; the filter's pass band is flat to about 1e-4 here. */
        assert_between(db, -0.1, 0.1);
        /* Phase 0: sample j is the input at time j / out (a shift of one output sample at
         * 16 kHz would be 0.39 rad). */
        assert_near(f.phase, 0.0, 1e-3);
        /* Nothing but the tone (the sine's own float rounding is 3e-8). */
        assert_below(f.residual, 1e-3);
        fm_audio_destroy(audio);
        wav_free(&w);
    }
}

static void what_would_alias_is_removed_when_going_down(void **state)
{
    (void)state;
    /* 10 kHz at 44.1 kHz is above 16 kHz's Nyquist frequency (8 kHz): it would fold to 6 kHz. */
    const uint32_t in = 44100, out = 16000, n = 22050;
    const double amp = 0.5;
    wav w;
    sine_wav(&w, in, 10000.0, amp, n);
    fm_audio *audio = parse_ok(&w, out);
    fm_audio_info info = info_of(audio);
    double sum = 0.0;
    for (uint32_t j = EDGE; j < info.sample_count - EDGE; j++)
        sum += (double)info.samples[j] * info.samples[j];
    double rms = sqrt(sum / (info.sample_count - 2 * EDGE));
    double db = 20.0 * log10(rms / (amp / sqrt(2.0)));
    print_message("44100 -> 16000 Hz, 10 kHz: %.1f dB\n", db);
    assert_below(db, -40.0);
    fm_audio_destroy(audio);
    wav_free(&w);

    /* And 7.5 kHz, just under 16 kHz's Nyquist frequency but past the pass band, is cut too
     * (the transition band ends at 8 kHz): at least 6 dB down. */
    sine_wav(&w, in, 7500.0, amp, n);
    audio = parse_ok(&w, out);
    info = info_of(audio);
    sine_fit f = fit_sine(info.samples, EDGE, info.sample_count - EDGE, out, 7500.0);
    print_message("44100 -> 16000 Hz, 7.5 kHz: %.1f dB\n", 20.0 * log10(f.amplitude / amp));
    assert_below(f.amplitude, amp / 2.0);
    fm_audio_destroy(audio);
    wav_free(&w);
}

static void the_sample_count_is_n_times_out_over_in_rounded(void **state)
{
    (void)state;
    /* 4411 -> 1600.36, 4412 -> 1600.73, 1 -> 0.36, 441 -> 160 exactly, 3 at 8 kHz -> 6. */
    static const struct {
        uint32_t n, in, out, want;
    } cases[] = {{4411, 44100, 16000, 1600}, {4412, 44100, 16000, 1601}, {1, 44100, 16000, 0},
                 {441, 44100, 16000, 160},   {3, 8000, 16000, 6},        {7, 48000, 44100, 6}};
    for (size_t k = 0; k < COUNT_OF(cases); k++) {
        assert_int_equal(expected_count(cases[k].n, cases[k].in, cases[k].out), cases[k].want);
        assert_int_equal(fm__resample_count(cases[k].n, cases[k].in, cases[k].out), cases[k].want);
        wav w;
        sine_wav(&w, cases[k].in, 100.0, 0.5, cases[k].n);
        fm_audio *audio = parse_ok(&w, cases[k].out);
        fm_audio_info info = info_of(audio);
        assert_int_equal(info.sample_count, cases[k].want);
        assert_float_exact(info.duration, (double)cases[k].want / cases[k].out);
        fm_audio_destroy(audio);
        wav_free(&w);
    }
    /* Exactly half a sample rounds up: 1 sample at 32 kHz -> 0.5 at 16 kHz -> 1. */
    assert_int_equal(fm__resample_count(1, 32000, 16000), 1);
}

static void a_constant_keeps_its_level_through_resampling(void **state)
{
    (void)state;
    /* The kernel's gain at 0 Hz is 1: the sum of a windowed sinc over its samples. */
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 44100, 16);
    chunk_begin(&w, "data", 2 * 4410);
    for (int i = 0; i < 4410; i++)
        put16(&w, 16384);
    riff_end(&w);
    fm_audio *audio = parse_ok(&w, 16000);
    fm_audio_info info = info_of(audio);
    for (uint32_t j = EDGE; j < info.sample_count - EDGE; j++)
        assert_near(info.samples[j], 0.5, 1e-4);
    fm_audio_destroy(audio);
    wav_free(&w);
}

/* ---- malformed files ----------------------------------------------------------------------- */

/* fm_audio_parse of w (named "t.wav") must fail with code and a message that starts with
 * "t.wav: byte <at>: " and contains `words`, leaving the output NULL. */
static void expect_fail_at(const wav *w, fm_result code, size_t at, const char *words)
{
    fm_audio *audio = (fm_audio *)(uintptr_t)1;
    fm_error err;
    fm_result r = fm_audio_parse(w->b, w->n, "t.wav", NULL, &audio, &err);
    char prefix[64];
    snprintf(prefix, sizeof prefix, "t.wav: byte %zu: ", at);
    if (r != code || err.code != code || strncmp(err.message, prefix, strlen(prefix)) != 0 ||
        !strstr(err.message, words))
        fail_msg("expected %s with \"%s...%s\", got %s: \"%s\"", fm_result_string(code), prefix,
                 words, fm_result_string(r), err.message);
    assert_null(audio);
}

/* A 16-bit mono file of 4 samples with fmt at 12 (body 20) and data at 36 (size field 40,
 * samples from 44). */
static void good_file(wav *w)
{
    riff_begin(w);
    fmt_chunk(w, 1, 1, 16000, 16);
    chunk_begin(w, "data", 8);
    for (int i = 0; i < 4; i++)
        put16(w, (uint32_t)(i * 1000));
    riff_end(w);
}

static void every_malformed_header_fails_at_its_byte(void **state)
{
    (void)state;
    wav w;
    memset(&w, 0, sizeof w);
    put(&w, "OggS\0\0\0\0\0\0\0\0\0\0\0\0", 16);
    expect_fail_at(&w, FM_ERR_PARSE, 0, "does not start with \"RIFF\"");
    wav_free(&w);
    put(&w, "RIF", 3);
    expect_fail_at(&w, FM_ERR_PARSE, 0, "does not start with \"RIFF\"");
    wav_free(&w);

    riff_begin(&w);
    memcpy(w.b + 8, "AVI ", 4);
    expect_fail_at(&w, FM_ERR_PARSE, 8, "form \"AVI \", not \"WAVE\"");
    wav_free(&w);

    /* No fmt: the walk ends at the end of the file (byte 12 + 8 + 2 = 22). */
    riff_begin(&w);
    chunk_begin(&w, "data", 2);
    put16(&w, 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_PARSE, 22, "no fmt chunk");
    wav_free(&w);

    /* No data: 12 + 24 = 36 bytes. */
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 16000, 16);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_PARSE, 36, "no data chunk");
    wav_free(&w);

    /* A fmt chunk of 14 bytes: its size field is at 16. */
    riff_begin(&w);
    chunk_begin(&w, "fmt ", 14);
    put16(&w, 1);
    put16(&w, 1);
    put32(&w, 16000);
    put32(&w, 32000);
    put16(&w, 2);
    chunk_begin(&w, "data", 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_PARSE, 16, "fewer than the 16");
    wav_free(&w);

    /* WAVE_FORMAT_EXTENSIBLE in 18 bytes. */
    riff_begin(&w);
    chunk_begin(&w, "fmt ", 18);
    put16(&w, 0xFFFE);
    put16(&w, 1);
    put32(&w, 16000);
    put32(&w, 32000);
    put16(&w, 2);
    put16(&w, 16);
    put16(&w, 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_PARSE, 16, "fewer than the 40 of WAVE_FORMAT_EXTENSIBLE");
    wav_free(&w);

    /* A chunk past the end of the file, after fmt: its size field is at 36 + 4. */
    riff_begin(&w);
    fmt_chunk(&w, 1, 1, 16000, 16);
    chunk_begin(&w, "LIST", 100);
    put32(&w, 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_PARSE, 40, "chunk \"LIST\" says 100 bytes but only 4 follow");
    wav_free(&w);

    /* The block align field (body + 12 = 32). */
    good_file(&w);
    w.b[32] = 3;
    expect_fail_at(&w, FM_ERR_PARSE, 32,
                   "block align 3 is not channels x bytes per sample "
                   "(1 x 2 = 2)");
    wav_free(&w);
}

static void unsupported_formats_and_ranges_are_named(void **state)
{
    (void)state;
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 0x55, 1, 44100, 0);
    chunk_begin(&w, "data", 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_UNSUPPORTED, 20, "format 0x0055 (MPEG Layer 3) is not supported");
    wav_free(&w);

    riff_begin(&w);
    fmt_extensible(&w, 0x55, 1, 44100, 16);
    chunk_begin(&w, "data", 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_UNSUPPORTED, 44, "sub-format 0x0055 (MPEG Layer 3)");
    wav_free(&w);

    riff_begin(&w);
    fmt_extensible(&w, 1, 1, 44100, 16);
    w.b[59] ^= 0xff; /* the last byte of the GUID (44 + 15) */
    chunk_begin(&w, "data", 0);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_UNSUPPORTED, 44, "sub-format GUID");
    wav_free(&w);

    /* 12-bit PCM (in 2 bytes per sample, as such files store it): bits at 34. */
    good_file(&w);
    w.b[34] = 12;
    expect_fail_at(&w, FM_ERR_UNSUPPORTED, 34, "12-bit PCM is not supported");
    wav_free(&w);
    good_file(&w);
    w.b[20] = 3; /* float in 16 bits */
    expect_fail_at(&w, FM_ERR_UNSUPPORTED, 34, "16-bit float is not supported");
    wav_free(&w);

    /* Channels at 22, rate at 24. */
    static const uint32_t channels[] = {0, 9};
    for (size_t k = 0; k < COUNT_OF(channels); k++) {
        good_file(&w);
        w.b[22] = (unsigned char)channels[k];
        char words[32];
        snprintf(words, sizeof words, "%u channels: 1 to 8", (unsigned)channels[k]);
        expect_fail_at(&w, FM_ERR_RANGE, 22, words);
        wav_free(&w);
    }
    static const uint32_t rates[] = {0, 800000};
    for (size_t k = 0; k < COUNT_OF(rates); k++) {
        good_file(&w);
        set32(&w, 24, rates[k]);
        char words[48];
        snprintf(words, sizeof words, "a sample rate of %u Hz", (unsigned)rates[k]);
        expect_fail_at(&w, FM_ERR_RANGE, 24, words);
        wav_free(&w);
    }
    /* 768 kHz itself is read. */
    good_file(&w);
    set32(&w, 24, 768000);
    fm_audio *audio = parse_ok(&w, 0);
    assert_int_equal(info_of(audio).source_rate, 768000);
    fm_audio_destroy(audio);
    wav_free(&w);
}

static void bad_samples_and_cut_data_fail_at_their_byte(void **state)
{
    (void)state;
    /* Float samples from byte 44; the third is NaN (byte 52), then one infinite. */
    static const float inf_nan[2] = {NAN, INFINITY};
    static const char *const words[2] = {"sample 2 (channel 0) is NaN",
                                         "sample 2 (channel 0) is infinite"};
    for (int k = 0; k < 2; k++) {
        wav w;
        riff_begin(&w);
        fmt_chunk(&w, 3, 1, 16000, 32);
        chunk_begin(&w, "data", 16);
        put_f32(&w, 0.0f);
        put_f32(&w, 0.5f);
        put_f32(&w, inf_nan[k]);
        put_f32(&w, 0.0f);
        riff_end(&w);
        expect_fail_at(&w, FM_ERR_NOT_FINITE, 52, words[k]);
        wav_free(&w);
    }
    /* Stereo: the right channel of sample 1 is at 44 + 8 + 4. And through the resampler. */
    wav w;
    riff_begin(&w);
    fmt_chunk(&w, 3, 2, 16000, 32);
    chunk_begin(&w, "data", 16);
    put_f32(&w, 0.0f);
    put_f32(&w, 0.5f);
    put_f32(&w, 0.25f);
    put_f32(&w, NAN);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_NOT_FINITE, 56, "sample 1 (channel 1) is NaN");
    fm_audio_desc d;
    fm_audio_desc_default(&d);
    d.sample_rate = 8000;
    fm_audio *audio = (fm_audio *)(uintptr_t)1;
    fm_error err;
    assert_int_equal(fm_audio_parse(w.b, w.n, "t.wav", &d, &audio, &err), FM_ERR_NOT_FINITE);
    assert_string_equal(err.message, "t.wav: byte 56: sample 1 (channel 1) is NaN");
    assert_null(audio);
    wav_free(&w);

    /* A double too large for a float. */
    riff_begin(&w);
    fmt_chunk(&w, 3, 1, 16000, 64);
    chunk_begin(&w, "data", 8);
    put_f64(&w, 1e300);
    riff_end(&w);
    expect_fail_at(&w, FM_ERR_NOT_FINITE, 44, "infinite as a float");
    wav_free(&w);

    /* The data chunk says 1000 bytes, 8 follow: its size field is at 40. */
    good_file(&w);
    set32(&w, 40, 1000);
    expect_fail_at(&w, FM_ERR_PARSE, 40, "the data chunk says 1000 bytes but only 8 follow");
    wav_free(&w);
    /* And the file cut inside the data chunk's header. */
    good_file(&w);
    w.n = 40;
    expect_fail_at(&w, FM_ERR_PARSE, 36, "no data chunk");
    wav_free(&w);

    /* Unnamed input is "<memory>". */
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_parse("RIFX", 4, NULL, NULL, &audio, &err), FM_ERR_UNSUPPORTED);
    assert_string_equal(err.message, "<memory>: byte 0: big-endian RIFX is not supported");
    assert_null(audio);
}

/* ---- files --------------------------------------------------------------------------------- */

static void files_are_read_within_their_limit(void **state)
{
    (void)state;
    char path[1024];
    snprintf(path, sizeof path, "%s/test_audio.wav", FM_TEST_OUT_DIR);
    wav w;
    good_file(&w);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(w.b, 1, w.n, fp), w.n);
    assert_int_equal(fclose(fp), 0);

    fm_audio *audio = NULL;
    fm_error err;
    assert_int_equal(fm_audio_load(path, NULL, &audio, &err), FM_OK);
    fm_audio_info info = info_of(audio);
    assert_int_equal(info.sample_count, 4);
    assert_float_exact(info.samples[3], 3000.0 / 32768.0);
    fm_audio_destroy(audio);

    /* Messages about the file start with its path. */
    w.b[32] = 5;
    fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(w.b, 1, w.n, fp), w.n);
    assert_int_equal(fclose(fp), 0);
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_load(path, NULL, &audio, &err), FM_ERR_PARSE);
    char want[1200];
    snprintf(want, sizeof want, "%s: byte 32: block align 5", path);
    assert_int_equal(strncmp(err.message, want, strlen(want)), 0);
    assert_null(audio);

    /* A file over max_file_bytes (52 bytes against 51). */
    fm_audio_desc d;
    fm_audio_desc_default(&d);
    d.max_file_bytes = w.n - 1;
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_load(path, &d, &audio, &err), FM_ERR_TOO_LARGE);
    assert_non_null(strstr(err.message, "larger than the limit of 51 bytes"));
    assert_null(audio);
    remove(path);
    wav_free(&w);

    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_load(FM_TEST_OUT_DIR, NULL, &audio, &err), FM_ERR_IO);
    assert_non_null(strstr(err.message, "is a directory"));
    assert_null(audio);
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_load("/nonexistent/speech.wav", NULL, &audio, &err), FM_ERR_IO);
    assert_string_equal(err.message,
                        "/nonexistent/speech.wav: cannot open: No such file or directory");
    assert_null(audio);
}

/* ---- allocation failures ------------------------------------------------------------------- */

typedef struct make_ctx {
    const wav *w;
    const char *path; /* NULL: parse */
    uint32_t rate;
} make_ctx;

static fm_result make_audio(void *ctx, const fm_allocator *allocator, void **made, fm_error *err)
{
    const make_ctx *c = ctx;
    fm_audio_desc d;
    fm_audio_desc_default(&d);
    d.sample_rate = c->rate;
    d.allocator = allocator;
    fm_audio **out = (fm_audio **)made;
    return c->path ? fm_audio_load(c->path, &d, out, err)
                   : fm_audio_parse(c->w->b, c->w->n, "t.wav", &d, out, err);
}

static void every_allocation_failure_gives_null_and_leaks_nothing(void **state)
{
    (void)state;
    char path[1024];
    snprintf(path, sizeof path, "%s/test_audio_alloc.wav", FM_TEST_OUT_DIR);
    wav w;
    sine_wav(&w, 44100, 440.0, 0.5, 441);
    FILE *fp = fopen(path, "wb");
    assert_non_null(fp);
    assert_int_equal(fwrite(w.b, 1, w.n, fp), w.n);
    assert_int_equal(fclose(fp), 0);
    /* Parse and load, at the file's rate (one block) and resampled (scratch, then the block);
     * loading also reads the file into a buffer. */
    const make_ctx cases[] = {{&w, NULL, 0}, {&w, NULL, 16000}, {&w, path, 0}, {&w, path, 16000}};
    const long attempts[] = {2, 3, 3, 4};
    for (size_t k = 0; k < COUNT_OF(cases); k++) {
        for (int mode = FM_TEST_FAIL_ONCE; mode <= FM_TEST_FAIL_FROM; mode++) {
            fm_test_alloc ta;
            void *made = NULL;
            fm_error err;
            long n = fm_test_fail_each_allocation_mode(&ta, mode, 10, make_audio, (void *)&cases[k],
                                                       &made, &err);
            assert_int_equal(n, attempts[k]);
            /* The audio is one block. */
            assert_int_equal(ta.live_blocks, 1);
            fm_audio_info info = info_of(made);
            assert_int_equal(info.sample_count, cases[k].rate ? 160 : 441);
            fm_audio_destroy(made);
            assert_int_equal(ta.live_blocks, 0);
            assert_int_equal(ta.live_bytes, 0);
        }
    }
    remove(path);
    wav_free(&w);
}

/* ---- arguments ----------------------------------------------------------------------------- */

static void bad_arguments_are_refused(void **state)
{
    (void)state;
    wav w;
    good_file(&w);
    fm_audio_desc d;
    fm_audio_desc_default(&d);
    assert_int_equal(d.struct_size, sizeof d);
    assert_int_equal(d.sample_rate, 0);
    assert_int_equal(d.max_file_bytes, 0);
    assert_null(d.allocator);
    fm_audio *audio = (fm_audio *)(uintptr_t)1;
    fm_error err;

    d.struct_size = 0;
    assert_int_equal(fm_audio_parse(w.b, w.n, NULL, &d, &audio, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(strncmp(err.message, "fm_audio_parse: desc->struct_size is 0", 38), 0);
    assert_null(audio);
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_load("x.wav", &d, &audio, &err), FM_ERR_INVALID_ARG);
    assert_int_equal(strncmp(err.message, "fm_audio_load: desc->struct_size", 32), 0);
    assert_null(audio);

    static const uint32_t bad[] = {1, 999, 192001, 768000};
    for (size_t k = 0; k < COUNT_OF(bad); k++) {
        fm_audio_desc_default(&d);
        d.sample_rate = bad[k];
        audio = (fm_audio *)(uintptr_t)1;
        assert_int_equal(fm_audio_parse(w.b, w.n, NULL, &d, &audio, &err), FM_ERR_INVALID_ARG);
        char want[128];
        snprintf(want, sizeof want,
                 "fm_audio_parse: desc->sample_rate must be 0 (the file's) or 1000 to 192000 "
                 "(got %u)",
                 (unsigned)bad[k]);
        assert_string_equal(err.message, want);
        assert_null(audio);
    }
    /* The ends of the range are taken: 4 samples at 16 kHz are 0.25 at 1 kHz, 48 at 192. */
    audio = parse_ok(&w, 1000);
    assert_int_equal(info_of(audio).sample_count, 0);
    fm_audio_destroy(audio);
    audio = parse_ok(&w, 192000);
    assert_int_equal(info_of(audio).sample_count, 48);
    fm_audio_destroy(audio);

    assert_int_equal(fm_audio_parse(w.b, w.n, NULL, NULL, NULL, &err), FM_ERR_INVALID_ARG);
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_parse(NULL, 4, NULL, NULL, &audio, &err), FM_ERR_INVALID_ARG);
    assert_string_equal(err.message, "fm_audio_parse: data must not be NULL");
    assert_null(audio);
    audio = (fm_audio *)(uintptr_t)1;
    assert_int_equal(fm_audio_load(NULL, NULL, &audio, &err), FM_ERR_INVALID_ARG);
    assert_null(audio);
    /* No data at all is not a WAV file (and err may be NULL). */
    assert_int_equal(fm_audio_parse(NULL, 0, NULL, NULL, &audio, NULL), FM_ERR_PARSE);

    /* Info: NULL audio, NULL info, a struct_size under 4; a shorter struct gets its fields. */
    audio = parse_ok(&w, 0);
    fm_audio_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    assert_int_equal(fm_audio_get_info(NULL, &info), FM_ERR_INVALID_ARG);
    assert_int_equal(fm_audio_get_info(audio, NULL), FM_ERR_INVALID_ARG);
    info.struct_size = 0;
    assert_int_equal(fm_audio_get_info(audio, &info), FM_ERR_INVALID_ARG);
    memset(&info, 0xab, sizeof info);
    info.struct_size = 12; /* struct_size, sample_rate, sample_count */
    assert_int_equal(fm_audio_get_info(audio, &info), FM_OK);
    assert_int_equal(info.struct_size, 12);
    assert_int_equal(info.sample_rate, 16000);
    assert_int_equal(info.sample_count, 4);
    assert_int_equal(info.source_rate, 0xabababab);
    fm_audio_destroy(audio);
    fm_audio_destroy(NULL);
    fm_audio_desc_default(NULL);
    wav_free(&w);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(pcm16_mono_reads_each_sample_as_its_value_over_32768),
        cmocka_unit_test(pcm8_is_unsigned_with_silence_at_128),
        cmocka_unit_test(pcm24_is_signed_three_bytes_over_2_to_the_23),
        cmocka_unit_test(pcm32_is_signed_over_2_to_the_31),
        cmocka_unit_test(float32_and_float64_are_read_as_stored),
        cmocka_unit_test(extensible_reads_its_pcm_and_float_sub_formats),
        cmocka_unit_test(channels_are_averaged_into_one),
        cmocka_unit_test(unknown_and_odd_chunks_are_skipped_with_their_pad_bytes),
        cmocka_unit_test(data_size_0_or_all_ones_is_read_to_the_end_of_the_file),
        cmocka_unit_test(a_tone_resampled_keeps_its_frequency_phase_and_amplitude),
        cmocka_unit_test(what_would_alias_is_removed_when_going_down),
        cmocka_unit_test(the_sample_count_is_n_times_out_over_in_rounded),
        cmocka_unit_test(a_constant_keeps_its_level_through_resampling),
        cmocka_unit_test(every_malformed_header_fails_at_its_byte),
        cmocka_unit_test(unsupported_formats_and_ranges_are_named),
        cmocka_unit_test(bad_samples_and_cut_data_fail_at_their_byte),
        cmocka_unit_test(files_are_read_within_their_limit),
        cmocka_unit_test(every_allocation_failure_gives_null_and_leaks_nothing),
        cmocka_unit_test(bad_arguments_are_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
