/* libFuzzer target for fm_audio_parse: the first byte picks the rate asked for (the file's,
 * 16 kHz, 8 kHz or 44.1 kHz), the rest is the file. Any bytes must either read or fail with
 * no audio and a printable message that starts with the name; what reads must have finite
 * samples (in [-1, 1] for PCM at the file's rate) and info consistent with the rate asked for.
 * The audio is read through an allocator that fails at a point the input picks (fuzz_alloc.h).
 * Build with -DFM_BUILD_FUZZERS=ON using clang, then run build/tests/fuzz_wav [corpus]. */
#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"

/* Resampling costs about 70 multiply-adds per output sample going up: a file that says 1 Hz
 * read at 44.1 kHz would make the fuzzer time out, so larger results are not resampled. */
#define MAX_RESAMPLED 100000u

typedef struct input {
    const uint8_t *data;
    size_t size;
} input;

static fm_result parse(const input *in, uint32_t rate, const fm_allocator *a, fm_audio **out,
                       fm_error *err)
{
    fm_audio_desc d;
    fm_audio_desc_default(&d);
    d.sample_rate = rate;
    d.allocator = a;
    *out = (fm_audio *)(uintptr_t)1; /* a failure must clear it */
    fm_result r = fm_audio_parse(in->data + 1, in->size - 1, "fuzz", &d, out, err);
    if (r != FM_OK) {
        if (*out || err->code != r || !fuzz_printable(err->message) ||
            strncmp(err->message, "fuzz: ", 6) != 0)
            abort();
    } else if (!*out || err->code != FM_OK) {
        abort();
    }
    return r;
}

/* The checks on what was read at `rate` (0: the file's), `count` samples of it (UINT32_MAX:
 * any). */
static void check(const fm_audio *audio, uint32_t rate, uint32_t count)
{
    fm_audio_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    if (fm_audio_get_info(audio, &info) != FM_OK)
        abort();
    uint32_t bits = info.source_bits;
    int pcm = info.source_encoding == FM_AUDIO_PCM;
    if (info.sample_rate != (rate ? rate : info.source_rate) || info.source_rate == 0 ||
        info.source_rate > 768000 || info.source_channels == 0 || info.source_channels > 8 ||
        info.reserved != 0 || (!pcm && info.source_encoding != FM_AUDIO_FLOAT) ||
        (pcm && bits != 8 && bits != 16 && bits != 24 && bits != 32) ||
        (!pcm && bits != 32 && bits != 64) ||
        info.duration != (double)info.sample_count / info.sample_rate ||
        (info.sample_count > 0 && !info.samples) ||
        (count != UINT32_MAX && info.sample_count != count))
        abort();
    int bounded = pcm && info.sample_rate == info.source_rate;
    for (uint32_t i = 0; i < info.sample_count; i++) {
        float s = info.samples[i];
        if (!isfinite(s) || (bounded && !(s >= -1.0f && s <= 1.0f)))
            abort();
    }
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    static const uint32_t RATES[4] = {0, 16000, 8000, 44100};
    const input *in = user;
    uint32_t rate = RATES[in->data[0] % 4];
    fm_audio *audio;
    fm_error err;
    fm_result r = parse(in, 0, a, &audio, &err);
    if (r != FM_OK)
        return r;
    if (first)
        check(audio, 0, UINT32_MAX);
    fm_audio_info info;
    memset(&info, 0, sizeof info);
    info.struct_size = sizeof info;
    if (fm_audio_get_info(audio, &info) != FM_OK)
        abort();
    fm_audio_destroy(audio);
    if (rate == 0 || rate == info.source_rate ||
        (double)info.sample_count * rate / info.source_rate > MAX_RESAMPLED)
        return r;
    /* The same file resampled: it read once, so it reads again but for memory. */
    r = parse(in, rate, a, &audio, &err);
    if (r != FM_OK) {
        if (r != FM_ERR_OUT_OF_MEMORY)
            abort();
        return r;
    }
    if (first) /* round(n * rate / source rate) */
        check(audio, rate,
              (uint32_t)floor((double)info.sample_count * rate / info.source_rate + 0.5));
    fm_audio_destroy(audio);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0)
        return 0;
    input in = {data, size};
    fuzz_twice(data, size, run, &in);
    return 0;
}
