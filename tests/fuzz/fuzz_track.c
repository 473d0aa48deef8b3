/* libFuzzer target for the track readers: the first byte picks the format (TSV, Rhubarb TSV,
 * Rhubarb JSON), the rest is the file. Any bytes must either read or fail with a message and
 * leave the track as it was; whatever reads must evaluate to finite values in [0, 1]. The
 * track is built through an allocator that fails once per input at a point the input picks
 * (fuzz_alloc.h), so its creation and growth fail too.
 * Build with -DFM_BUILD_FUZZERS=ON using clang, then run build/tests/fuzz_track [corpus]. */
#include <facemuscle/facemuscle.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"

static fm_rig *rig;
static fm_phonemes *phonemes;
static float values[4096];

typedef struct input {
    const uint8_t *data;
    size_t size;
} input;

static fm_result run(void *user, const fm_allocator *a, int first)
{
    const input *in = user;
    const uint8_t *data = in->data;
    size_t size = in->size;
    int32_t format = FM_TRACK_FORMAT_TSV + data[0] % 3;
    fm_track_desc td;
    fm_track_desc_default(&td);
    td.phoneme_capacity = 4;
    td.allocator = a;
    fm_track *track = NULL;
    fm_error err;
    fm_result r = fm_track_create(phonemes, &td, &track, &err);
    if (r != FM_OK) {
        if (track || r != FM_ERR_OUT_OF_MEMORY || err.code != r)
            abort();
        return r;
    }
    /* One phoneme before the file, which a failed read must keep. */
    if (fm_track_add_phoneme(track, -2.0, -1.0, 1, 1.0f, NULL) != FM_OK)
        abort();
    r = fm_track_parse(track, (const char *)data + 1, size - 1, "fuzz", format, &err);
    fm_track_info info = {.struct_size = sizeof info};
    if (fm_track_get_info(track, &info) != FM_OK)
        abort();
    if (r != FM_OK) {
        /* "fuzz:line:column: ..." in printable bytes (out of memory has no place), and the
         * earlier phoneme kept as it was. */
        fm_timed_phoneme kept;
        if (err.code != r || info.phoneme_count != 1 ||
            fm_track_get_phoneme(track, 0, &kept) != FM_OK || kept.start != -2.0 ||
            kept.end != -1.0 || !fuzz_printable(err.message) || err.message[0] == '\0')
            abort();
        if (r != FM_ERR_OUT_OF_MEMORY &&
            (strncmp(err.message, "fuzz:", 5) != 0 || err.line == 0 || err.column == 0))
            abort();
    } else if (first) {
        fm_rig_info ri = {.struct_size = sizeof ri};
        if (fm_rig_get_info(rig, &ri) != FM_OK ||
            ri.action_unit_count > sizeof values / sizeof values[0])
            abort();
        uint32_t n = ri.action_unit_count;
        double end = info.end_time;
        for (int i = 0; i <= 8; i++) {
            float presence;
            if (fm_track_evaluate(track, -2.0 + (end + 3.0) * i / 8.0, values, n, &presence) !=
                FM_OK)
                abort();
            for (uint32_t k = 0; k < n; k++)
                if (!(values[k] >= 0.0f && values[k] <= 1.0f))
                    abort();
            if (!(presence >= 0.0f && presence <= 1.0f))
                abort();
        }
    }
    fm_track_destroy(track);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (!rig) {
        if (fm_rig_create_default(NULL, &rig, NULL) != FM_OK ||
            fm_phonemes_create(rig, NULL, &phonemes, NULL) != FM_OK)
            abort();
    }
    if (size == 0)
        return 0;
    input in = {data, size};
    fuzz_twice(data, size, run, &in);
    return 0;
}
