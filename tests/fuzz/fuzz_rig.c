/* libFuzzer target for the rig file reader: any bytes must either read or fail with a
 * "fuzz:line:column: " message in printable bytes and no object; whatever reads must write and
 * read back to the same text. Inputs that could name a mesh file ("obj", or any \u escape that
 * might spell it) are skipped, so the fuzzer never opens files. Every input is also read with
 * an allocation failing (fuzz_alloc.h). Build with
 * -DFM_BUILD_FUZZERS=ON using clang, then run build/tests/fuzz_rig [corpus folder]. */
#include <facemuscle/facemuscle.h>

#include <stdlib.h>
#include <string.h>

#include "fuzz_alloc.h"
#include "fuzz_buffer.h"

static int contains(const uint8_t *data, size_t size, const char *word)
{
    size_t n = strlen(word);
    for (size_t i = 0; i + n <= size; i++)
        if (memcmp(data + i, word, n) == 0)
            return 1;
    return 0;
}

static buffer write_all(const fm_rig *rig, const fm_expressions *ex, const fm_phonemes *ph)
{
    buffer b = {NULL, 0, 0};
    if (fm_rig_write(rig, ex, ph, NULL, append, &b, NULL) != FM_OK)
        abort();
    return b;
}

typedef struct input {
    const uint8_t *data;
    size_t size;
    int visemes; /* the text names "visemes" */
} input;

/* Written, read back and written again, the text must not change. */
static void check_round_trip(const fm_rig *rig, const fm_phonemes *ph)
{
    buffer first = write_all(rig, NULL, ph);
    fm_rig *again = NULL;
    fm_phonemes *again_ph = NULL;
    if (fm_rig_parse(first.data, first.size, "again", NULL, &again, NULL,
                     ph ? &again_ph : NULL, NULL) != FM_OK)
        abort();
    buffer second = write_all(again, NULL, again_ph);
    if (first.size != second.size || memcmp(first.data, second.data, first.size) != 0)
        abort();
    free(first.data);
    free(second.data);
    fm_phonemes_destroy(again_ph);
    fm_rig_destroy(again);
}

static fm_result run(void *user, const fm_allocator *a, int first)
{
    const input *in = user;
    fm_rig_file_desc desc;
    fm_rig_file_desc_default(&desc);
    desc.allocator = a;
    fm_rig *rig = NULL;
    fm_phonemes *ph = NULL;
    fm_error err;
    /* Visemes only where the file gives some: the default ones and the built-in expressions
     * need action units few small rigs have, and would end most runs early. */
    fm_phonemes **want_ph = in->visemes ? &ph : NULL;
    fm_result r = fm_rig_parse((const char *)in->data, in->size, "fuzz", &desc, &rig, NULL,
                               want_ph, &err);
    if (r != FM_OK) {
        if (rig || ph || err.code != r || err.message[0] == '\0' || !fuzz_printable(err.message))
            abort();
        if (r == FM_ERR_PARSE &&
            (strncmp(err.message, "fuzz:", 5) != 0 || err.line == 0 || err.column == 0))
            abort();
        return r;
    }
    if (first)
        check_round_trip(rig, ph);
    fm_phonemes_destroy(ph);
    fm_rig_destroy(rig);
    return r;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (contains(data, size, "obj") || contains(data, size, "\\u"))
        return 0;
    input in = {data, size, contains(data, size, "\"visemes\"")};
    fuzz_twice(data, size, run, &in);
    return 0;
}
