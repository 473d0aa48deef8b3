/* WAV files into mono float samples: the RIFF chunks are walked, the fmt chunk checked, the
 * data averaged to one channel and, when the caller asks for another rate, resampled
 * (resample.h). Every message names the byte offset of the field at fault. */
#include "facemuscle/facemuscle.h"

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "alloc.h"
#include "block.h"
#include "error.h"
#include "resample.h"
#include "text.h"

/* The default max_file_bytes: a WAV file is far larger than the text files (256 MiB). */
#define AUDIO_FILE_BYTES_DEFAULT ((uint64_t)1 << 30)
#define AUDIO_MAX_CHANNELS 8u
#define AUDIO_MAX_SOURCE_RATE 768000u
#define AUDIO_MIN_RATE 1000u
#define AUDIO_MAX_RATE 192000u
#define AUDIO_MAX_SAMPLES ((uint64_t)1 << 31)
/* Input frames beyond this would overflow the resampler's count (and memory anyway). */
#define AUDIO_MAX_FRAMES ((uint64_t)1 << 44)

#define FORMAT_PCM 0x0001u
#define FORMAT_FLOAT 0x0003u
#define FORMAT_EXTENSIBLE 0xFFFEu

struct fm_audio {
    fm_allocator alloc;
    size_t block_size;
    fm_audio_info info; /* info.samples points into the block */
};

/* The fmt chunk, checked. */
typedef struct wav_format {
    uint32_t encoding; /* FORMAT_PCM or FORMAT_FLOAT (an extensible file's sub-format) */
    uint32_t channels;
    uint32_t rate;
    uint32_t bits;        /* per sample, as stored */
    uint32_t block_align; /* bytes per frame: channels x bits / 8 */
} wav_format;

typedef struct wav_reader {
    const unsigned char *d;
    size_t size;
    const char *name; /* for messages */
    fm_error *err;
} wav_reader;

static uint32_t rd16(const unsigned char *p) { return (uint32_t)p[0] | (uint32_t)p[1] << 8; }
static uint32_t rd32(const unsigned char *p)
{
    return (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
}

/* A four-byte id as text for messages: bytes outside printable ASCII as '?'. */
static void id_text(const unsigned char *p, char out[5])
{
    for (int i = 0; i < 4; i++)
        out[i] = (p[i] >= 0x20 && p[i] < 0x7f) ? (char)p[i] : '?';
    out[4] = '\0';
}

/* Formats a reader does not decode, named in its message. */
static const char *format_name(uint32_t tag)
{
    static const struct {
        uint16_t tag;
        const char *name;
    } NAMES[] = {
        {0x0000, "unknown"},   {0x0002, "Microsoft ADPCM"},
        {0x0006, "A-law"},     {0x0007, "mu-law"},
        {0x0011, "IMA ADPCM"}, {0x0031, "GSM 6.10"},
        {0x0050, "MPEG"},      {0x0055, "MPEG Layer 3"},
        {0x00FF, "AAC"},       {0x0161, "Windows Media Audio"},
        {0x2000, "AC-3"},      {0x2001, "DTS"},
    };
    for (size_t i = 0; i < sizeof NAMES / sizeof NAMES[0]; i++)
        if (NAMES[i].tag == tag)
            return NAMES[i].name;
    return "a format this reader does not know";
}

/* "name: byte N: ..." */
static fm_result fail_at(const wav_reader *r, fm_result code, size_t at, const char *fmt, ...)
    FM_PRINTF(4, 5);
static fm_result fail_at(const wav_reader *r, fm_result code, size_t at, const char *fmt, ...)
{
    if (r->err) {
        char where[FM_ERROR_MESSAGE_SIZE];
        snprintf(where, sizeof where, "%s: byte %llu", r->name, (unsigned long long)at);
        va_list ap;
        va_start(ap, fmt);
        fm__fail_in(r->err, code, where, fmt, ap);
        va_end(ap);
    }
    return code;
}

/* The fmt chunk whose body, `len` bytes, starts at `body` (its size field at body - 4). */
static fm_result read_format(const wav_reader *r, size_t body, uint32_t len, wav_format *f)
{
    const unsigned char *p = r->d + body;
    if (len < 16)
        return fail_at(r, FM_ERR_PARSE, body - 4,
                       "the fmt chunk has %u bytes, fewer than the 16 of a format", (unsigned)len);
    uint32_t tag = rd16(p);
    uint32_t encoding = tag;
    if (tag == FORMAT_EXTENSIBLE) {
        /* The sub-format is a GUID whose first two bytes are the format code and whose other
         * fourteen are the same for every WAVE_FORMAT_* code. */
        static const unsigned char GUID_TAIL[14] = {0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80,
                                                    0x00, 0x00, 0xAA, 0x00, 0x38, 0x9B, 0x71};
        if (len < 40)
            return fail_at(r, FM_ERR_PARSE, body - 4,
                           "the fmt chunk has %u bytes, fewer than the 40 of "
                           "WAVE_FORMAT_EXTENSIBLE",
                           (unsigned)len);
        if (memcmp(p + 26, GUID_TAIL, sizeof GUID_TAIL) != 0)
            return fail_at(r, FM_ERR_UNSUPPORTED, body + 24,
                           "the sub-format GUID is not a WAVE_FORMAT code (a vendor's format) "
                           "and is not supported");
        encoding = rd16(p + 24);
        if (encoding != FORMAT_PCM && encoding != FORMAT_FLOAT)
            return fail_at(r, FM_ERR_UNSUPPORTED, body + 24,
                           "sub-format 0x%04x (%s) is not supported", (unsigned)encoding,
                           format_name(encoding));
    } else if (tag != FORMAT_PCM && tag != FORMAT_FLOAT) {
        return fail_at(r, FM_ERR_UNSUPPORTED, body, "format 0x%04x (%s) is not supported",
                       (unsigned)tag, format_name(tag));
    }
    uint32_t channels = rd16(p + 2), rate = rd32(p + 4), align = rd16(p + 12), bits = rd16(p + 14);
    if (channels == 0 || channels > AUDIO_MAX_CHANNELS)
        return fail_at(r, FM_ERR_RANGE, body + 2, "%u channels: 1 to %u are read",
                       (unsigned)channels, AUDIO_MAX_CHANNELS);
    if (rate == 0 || rate > AUDIO_MAX_SOURCE_RATE)
        return fail_at(r, FM_ERR_RANGE, body + 4,
                       "a sample rate of %u Hz: 1 Hz to 768 kHz are read", (unsigned)rate);
    if (encoding == FORMAT_PCM && bits != 8 && bits != 16 && bits != 24 && bits != 32)
        return fail_at(r, FM_ERR_UNSUPPORTED, body + 14,
                       "%u-bit PCM is not supported (8, 16, 24 or 32-bit is)", (unsigned)bits);
    if (encoding == FORMAT_FLOAT && bits != 32 && bits != 64)
        return fail_at(r, FM_ERR_UNSUPPORTED, body + 14,
                       "%u-bit float is not supported (32 or 64-bit is)", (unsigned)bits);
    if (align != channels * (bits / 8))
        return fail_at(r, FM_ERR_PARSE, body + 12,
                       "block align %u is not channels x bytes per sample (%u x %u = %u)",
                       (unsigned)align, (unsigned)channels, (unsigned)(bits / 8),
                       (unsigned)(channels * (bits / 8)));
    f->encoding = encoding;
    f->channels = channels;
    f->rate = rate;
    f->bits = bits;
    f->block_align = align;
    return FM_OK;
}

/* Walks the chunks after the 12-byte RIFF header for the first fmt and data chunks: the data
 * as [*data_at, *data_at + *data_len). */
static fm_result find_chunks(const wav_reader *r, wav_format *f, size_t *data_at, size_t *data_len)
{
    const size_t size = r->size;
    size_t pos = 12;
    int have_fmt = 0, have_data = 0;
    while (!(have_fmt && have_data) && size - pos >= 8) {
        const unsigned char *head = r->d + pos;
        uint32_t len = rd32(head + 4);
        size_t body = pos + 8, left = size - body;
        if (memcmp(head, "data", 4) == 0 && !have_data) {
            have_data = 1;
            *data_at = body;
            if (len == 0 || len == 0xFFFFFFFFu) {
                /* Written before its length was known: the samples run to the end. */
                *data_len = left;
                pos = size;
                break;
            }
            if (len > left)
                return fail_at(r, FM_ERR_PARSE, pos + 4,
                               "the data chunk says %lu bytes but only %llu follow: the "
                               "recording is cut short",
                               (unsigned long)len, (unsigned long long)left);
            *data_len = len;
        } else {
            if (len > left) {
                char id[5];
                id_text(head, id);
                return fail_at(r, FM_ERR_PARSE, pos + 4,
                               "chunk \"%s\" says %lu bytes but only %llu follow: it runs past "
                               "the end of the file",
                               id, (unsigned long)len, (unsigned long long)left);
            }
            if (memcmp(head, "fmt ", 4) == 0 && !have_fmt) {
                fm_result res = read_format(r, body, len, f);
                if (res != FM_OK)
                    return res;
                have_fmt = 1;
            }
        }
        /* An odd-sized chunk is followed by a pad byte (which a file may lack at its end). */
        size_t next = body + len;
        pos = (len % 2 == 1 && next < size) ? next + 1 : next;
    }
    if (!have_fmt)
        return fail_at(r, FM_ERR_PARSE, pos, "no fmt chunk before the end of the file");
    if (!have_data)
        return fail_at(r, FM_ERR_PARSE, pos, "no data chunk before the end of the file");
    return FM_OK;
}

/* Frame i's channels averaged into one value, or a failure naming the sample at fault. */
static fm_result decode_frame(const wav_reader *r, const wav_format *f, size_t at, uint64_t i,
                              float *out)
{
    const unsigned char *p = r->d + at;
    const uint32_t step = f->bits / 8;
    double sum = 0.0;
    if (f->encoding == FORMAT_PCM) {
        for (uint32_t c = 0; c < f->channels; c++, p += step) {
            switch (f->bits) {
            case 8: sum += ((double)p[0] - 128.0) / 128.0; break;
            case 16: sum += (double)(int16_t)rd16(p) / 32768.0; break;
            case 24: {
                /* Sign-extend by placing the three bytes at the top of 32 bits. */
                int32_t v =
                    (int32_t)((uint32_t)p[0] << 8 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 24);
                sum += (double)(v / 256) / 8388608.0;
                break;
            }
            default: sum += (double)(int32_t)rd32(p) / 2147483648.0; break;
            }
        }
    } else {
        for (uint32_t c = 0; c < f->channels; c++, p += step) {
            double v;
            if (f->bits == 32) {
                float x;
                uint32_t bits = rd32(p);
                memcpy(&x, &bits, sizeof x);
                v = x;
            } else {
                uint64_t bits = (uint64_t)rd32(p) | (uint64_t)rd32(p + 4) << 32;
                memcpy(&v, &bits, sizeof v);
            }
            if (!isfinite(v))
                return fail_at(r, FM_ERR_NOT_FINITE, at + (size_t)c * step,
                               "sample %llu (channel %u) is %s", (unsigned long long)i, (unsigned)c,
                               isnan(v) ? "NaN" : "infinite");
            /* Divided before adding: two huge doubles must not add up to infinity. */
            sum += v / f->channels;
        }
        if (fabs(sum) > FLT_MAX)
            return fail_at(r, FM_ERR_NOT_FINITE, at,
                           "sample %llu is %g, which is infinite as a float", (unsigned long long)i,
                           sum);
        *out = (float)sum;
        return FM_OK;
    }
    *out = (float)(sum / f->channels);
    return FM_OK;
}

static fm_result decode_all(const wav_reader *r, const wav_format *f, size_t data_at,
                            uint64_t frames, float *out)
{
    for (uint64_t i = 0; i < frames; i++) {
        fm_result res = decode_frame(r, f, data_at + (size_t)i * f->block_align, i, &out[i]);
        if (res != FM_OK)
            return res;
    }
    return FM_OK;
}

static void plan(fm__layout *l, fm_audio *audio, uint64_t count)
{
    float *samples;
    FM_LAYOUT_TAKE(l, samples, (size_t)count);
    audio->info.samples = samples;
}

static fm_result read_wav(const wav_reader *r, const fm_audio_desc *desc, const fm_allocator *a,
                          fm_audio **out)
{
    const unsigned char *d = r->d;
    if (r->size < 4 || memcmp(d, "RIFF", 4) != 0) {
        if (r->size >= 4 && memcmp(d, "RIFX", 4) == 0)
            return fail_at(r, FM_ERR_UNSUPPORTED, 0, "big-endian RIFX is not supported");
        if (r->size >= 4 && memcmp(d, "RF64", 4) == 0)
            return fail_at(r, FM_ERR_UNSUPPORTED, 0, "RF64 (64-bit WAV) is not supported");
        return fail_at(r, FM_ERR_PARSE, 0, "not a WAV file: it does not start with \"RIFF\"");
    }
    if (r->size < 12)
        return fail_at(r, FM_ERR_PARSE, r->size < 8 ? 4 : 8,
                       "a RIFF file that ends before its form type");
    if (memcmp(d + 8, "WAVE", 4) != 0) {
        char id[5];
        id_text(d + 8, id);
        return fail_at(r, FM_ERR_PARSE, 8, "a RIFF file of form \"%s\", not \"WAVE\"", id);
    }
    wav_format f = {0};
    size_t data_at = 0, data_len = 0;
    fm_result res = find_chunks(r, &f, &data_at, &data_len);
    if (res != FM_OK)
        return res;

    /* A last partial frame (a file cut inside a frame) is dropped. */
    uint64_t frames = data_len / f.block_align;
    uint32_t rate = desc->sample_rate ? desc->sample_rate : f.rate;
    if (frames >= AUDIO_MAX_FRAMES)
        return fail_at(r, FM_ERR_TOO_LARGE, data_at, "%llu frames are more than this reader takes",
                       (unsigned long long)frames);
    uint64_t count = rate == f.rate ? frames : fm__resample_count(frames, f.rate, rate);
    if (count > AUDIO_MAX_SAMPLES)
        return fail_at(r, FM_ERR_TOO_LARGE, data_at,
                       "%llu samples at %u Hz, more than the 2^31 an audio holds",
                       (unsigned long long)count, (unsigned)rate);

    /* When resampling, the mono samples at the file's rate and the kernel go to scratch. */
    float *scratch = NULL;
    size_t scratch_size = 0;
    if (rate != f.rate && frames > 0) {
        if (fm__mul_size((size_t)frames + FM_RESAMPLE_TABLE_SIZE, sizeof(float), &scratch_size))
            return fail_at(r, FM_ERR_TOO_LARGE, data_at, "%llu frames do not fit in memory",
                           (unsigned long long)frames);
        scratch = fm__alloc(a, scratch_size);
        if (!scratch)
            return fm__fail(r->err, FM_ERR_OUT_OF_MEMORY,
                            "%s: out of memory for %llu samples to resample", r->name,
                            (unsigned long long)frames);
        res = decode_all(r, &f, data_at, frames, scratch);
        if (res != FM_OK) {
            fm__free(a, scratch, scratch_size);
            return res;
        }
    }

    fm__layout l = fm__layout_sizing();
    fm_audio sizing;
    fm__layout_take(&l, 1, sizeof sizing);
    plan(&l, &sizing, count);
    fm_audio *audio = l.overflow ? NULL : fm__alloc(a, l.size);
    if (!audio) {
        fm__free(a, scratch, scratch_size);
        return fm__fail(r->err, FM_ERR_OUT_OF_MEMORY, "%s: out of memory for %llu samples", r->name,
                        (unsigned long long)count);
    }
    size_t block_size = l.size;
    l = fm__layout_over(audio);
    fm__layout_take(&l, 1, sizeof *audio);
    memset(audio, 0, sizeof *audio);
    plan(&l, audio, count);
    float *samples = (float *)audio->info.samples;
    if (scratch) {
        float *table = scratch + frames;
        fm__resample_table(table);
        fm__resample(scratch, (size_t)frames, f.rate, samples, (size_t)count, rate, table);
        fm__free(a, scratch, scratch_size);
    } else {
        res = decode_all(r, &f, data_at, frames, samples);
        if (res != FM_OK) {
            fm__free(a, audio, block_size);
            return res;
        }
    }
    audio->alloc = *a;
    audio->block_size = block_size;
    fm_audio_info *info = &audio->info;
    info->struct_size = (uint32_t)sizeof *info;
    info->sample_rate = rate;
    info->sample_count = (uint32_t)count;
    info->source_rate = f.rate;
    info->source_channels = f.channels;
    info->source_bits = f.bits;
    info->source_encoding = f.encoding == FORMAT_PCM ? FM_AUDIO_PCM : FM_AUDIO_FLOAT;
    info->reserved = 0;
    info->duration = (double)count / rate;
    *out = audio;
    return FM_OK;
}

void fm_audio_desc_default(fm_audio_desc *desc)
{
    if (!desc)
        return;
    memset(desc, 0, sizeof *desc);
    desc->struct_size = (uint32_t)sizeof *desc;
}

/* The checks both entry points share: clears *out, reads desc into d. */
static fm_result open_desc(const char *fn, const fm_audio_desc *desc, fm_audio **out,
                           fm_audio_desc *d, fm_allocator *a, fm_error *err)
{
    if (!out)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: out must not be NULL", fn);
    *out = NULL;
    fm_audio_desc_default(d);
    fm_result res = fm__desc_read(err, fn, "desc", d, sizeof *d, desc);
    if (res != FM_OK)
        return res;
    if (d->sample_rate != 0 && (d->sample_rate < AUDIO_MIN_RATE || d->sample_rate > AUDIO_MAX_RATE))
        return fm__fail(err, FM_ERR_INVALID_ARG,
                        "%s: desc->sample_rate must be 0 (the file's) or %u to %u (got %u)", fn,
                        AUDIO_MIN_RATE, AUDIO_MAX_RATE, (unsigned)d->sample_rate);
    fm__allocator_resolve(d->allocator, a);
    return FM_OK;
}

fm_result fm_audio_parse(const void *data, size_t size, const char *name, const fm_audio_desc *desc,
                         fm_audio **out, fm_error *err)
{
    static const char fn[] = "fm_audio_parse";
    fm_audio_desc d;
    fm_allocator a;
    fm_result res = open_desc(fn, desc, out, &d, &a, err);
    if (res != FM_OK)
        return res;
    if (!data && size > 0)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: data must not be NULL", fn);
    wav_reader r = {data ? (const unsigned char *)data : (const unsigned char *)"", size,
                    name ? name : "<memory>", err};
    res = read_wav(&r, &d, &a, out);
    if (res == FM_OK)
        fm__ok(err);
    return res;
}

fm_result fm_audio_load(const char *path, const fm_audio_desc *desc, fm_audio **out, fm_error *err)
{
    static const char fn[] = "fm_audio_load";
    fm_audio_desc d;
    fm_allocator a;
    fm_result res = open_desc(fn, desc, out, &d, &a, err);
    if (res != FM_OK)
        return res;
    if (!path)
        return fm__fail(err, FM_ERR_INVALID_ARG, "%s: path must not be NULL", fn);
    uint64_t limit = d.max_file_bytes ? d.max_file_bytes : AUDIO_FILE_BYTES_DEFAULT;
    char *bytes;
    size_t size;
    res = fm__text_read_file_limited(&a, path, limit, &bytes, &size, err);
    if (res != FM_OK)
        return res;
    wav_reader r = {(const unsigned char *)bytes, size, path, err};
    res = read_wav(&r, &d, &a, out);
    fm__free(&a, bytes, size + 1);
    if (res == FM_OK)
        fm__ok(err);
    return res;
}

void fm_audio_destroy(fm_audio *audio)
{
    if (!audio)
        return;
    fm_allocator a = audio->alloc;
    fm__free(&a, audio, audio->block_size);
}

fm_result fm_audio_get_info(const fm_audio *audio, fm_audio_info *info)
{
    if (!audio)
        return FM_ERR_INVALID_ARG;
    return fm__info_write(info, &audio->info, sizeof audio->info);
}
