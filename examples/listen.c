/* Listening through PocketSphinx (listen.h): free phoneme recognition with its allphone search,
 * forced alignment to a transcript with a grammar of the transcript's phones, and the former
 * fed chunk by chunk. */
#define _POSIX_C_SOURCE 200809L

#include "listen.h"

#include "cli.h"

#include <facemuscle/facemuscle.h>

#include <pocketsphinx.h>
#include <sphinxbase/fsg_model.h>

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef LISTEN_ESPEAK
#include <espeak-ng/speak_lib.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>
#endif

#ifndef LISTEN_MODEL_DIR
#error "LISTEN_MODEL_DIR must name PocketSphinx's en-us model folder (examples/CMakeLists.txt)"
#endif

#define FRAME_RATE 100      /* PocketSphinx's frames per second (-frate) */
#define ALLPHONE "allphone" /* the searches' names */
#define ALIGN "align"
#define PHONE_WORD_PREFIX "ph_" /* a phone added to the dictionary as a word of its own */
#define SILENCE_WORD "<sil>"    /* the model's silence, from its noise dictionary */
#define SILENCE_PROBABILITY 0.5 /* of a pause between two words of a transcript */
#define MAX_ALTERNATIVES 8      /* pronunciations of a word tried: "word", "word(2)", ... */
#define ALIGN_BEAM 1e-200       /* the aligner's beams (-beam, -pbeam, -wbeam) */
#define MAX_WORD 256            /* bytes of a transcript's word */
#define CLOSURE_MIN 0.10        /* seconds: the shortest lip closure handed to the face */
#define NEIGHBOUR_MIN 0.03      /* seconds a neighbour keeps when a closure grows into it */

struct listener {
    char program[64];
    cmd_ln_t *config;
    ps_decoder_t *ps;
    logmath_t *logmath; /* the decoder's */
    float lw;           /* language weight, applied to the grammar's probabilities */
    /* Streaming. */
    int streaming;
    size_t stream_samples; /* fed since listen_stream_begin */
    int settled_frames;    /* phones ending before this frame were given out */
    double latency_sum, latency_max;
    size_t latency_count;
    short *pcm; /* int16 conversion buffer */
    size_t pcm_capacity;
};

/* The 39 phones of the en-us model (CMUdict's ARPAbet without stress). */
static const char *const PHONES[] = {"AA", "AE", "AH", "AO", "AW", "AY", "B",  "CH", "D",  "DH",
                                     "EH", "ER", "EY", "F",  "G",  "HH", "IH", "IY", "JH", "K",
                                     "L",  "M",  "N",  "NG", "OW", "OY", "P",  "R",  "S",  "SH",
                                     "T",  "TH", "UH", "UW", "V",  "W",  "Y",  "Z",  "ZH"};

static int fail(const listener *l, const char *what)
{
    fprintf(stderr, "%s: %s\n", l->program, what);
    return 1;
}

static int fail_out_of_memory(const listener *l) { return fail(l, "out of memory"); }

listener *listen_create(const char *program, const listen_options *options)
{
    listen_options defaults;
    memset(&defaults, 0, sizeof defaults);
    const listen_options *o = options ? options : &defaults;
    /* LISTEN_MODEL_DIR holds the acoustic model (en-us/), the dictionary and the phone LM. */
    const char *model = o->model_dir ? o->model_dir : LISTEN_MODEL_DIR "/en-us";
    char dict[1024], phone_lm[1024];
    const char *name = program ? program : "listen";
    if (o->dictionary)
        snprintf(dict, sizeof dict, "%s", o->dictionary);
    else
        snprintf(dict, sizeof dict, "%s/cmudict-en-us.dict", LISTEN_MODEL_DIR);
    if (o->phone_lm)
        snprintf(phone_lm, sizeof phone_lm, "%s", o->phone_lm);
    else
        snprintf(phone_lm, sizeof phone_lm, "%s/en-us-phone.lm.bin", LISTEN_MODEL_DIR);
    listener *l = calloc(1, sizeof *l);
    if (!l) {
        fprintf(stderr, "%s: out of memory\n", name);
        return NULL;
    }
    snprintf(l->program, sizeof l->program, "%s", name);
    /* Phone recognition with context-independent phones: on espeak-ng speech about as
     * accurate as triphones (median onset error 9-10 ms either way) and 40 times faster, fast
     * enough to stream (0.07 x real time against 3.4). Silence is kept in the frames, so that
     * times are those of the file. */
    l->config = cmd_ln_init(NULL, ps_args(), TRUE, "-hmm", model, "-dict", dict, "-beam", "1e-20",
                            "-pbeam", "1e-20", "-lw", "1.0", "-allphone_ci", "yes",
                            "-remove_silence", "no", "-fsgusefiller", "no", "-bestpath", "no",
                            "-logfn", o->quiet ? "/dev/null" : "/dev/stderr", NULL);
    if (!l->config) {
        fprintf(stderr, "%s: PocketSphinx refused its settings\n", name);
        free(l);
        return NULL;
    }
    l->ps = ps_init(l->config);
    if (!l->ps) {
        fprintf(stderr, "%s: PocketSphinx could not load the model %s with the dictionary %s\n",
                name, model, dict);
        listen_destroy(l);
        return NULL;
    }
    l->logmath = ps_get_logmath(l->ps);
    l->lw = (float)cmd_ln_float32_r(l->config, "-lw");
    for (size_t i = 0; i < sizeof PHONES / sizeof PHONES[0]; i++) {
        char word[16];
        snprintf(word, sizeof word, PHONE_WORD_PREFIX "%s", PHONES[i]);
        if (ps_add_word(l->ps, word, PHONES[i], FALSE) < 0) {
            fprintf(stderr, "%s: PocketSphinx's model has no phone %s\n", name, PHONES[i]);
            listen_destroy(l);
            return NULL;
        }
    }
    if (ps_set_allphone_file(l->ps, ALLPHONE, phone_lm) != 0) {
        fprintf(stderr, "%s: PocketSphinx could not load the phone language model %s\n", name,
                phone_lm);
        listen_destroy(l);
        return NULL;
    }
    return l;
}

void listen_destroy(listener *l)
{
    if (!l)
        return;
    if (l->ps)
        ps_free(l->ps);
    if (l->config)
        cmd_ln_free_r(l->config);
    free(l->pcm);
    free(l);
}

char *listen_read_dialog(const char *program, const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "%s: cannot open %s: %s\n", program, path, strerror(errno));
        return NULL;
    }
    char *text = malloc(LISTEN_MAX_DIALOG + 1);
    size_t n = text ? fread(text, 1, LISTEN_MAX_DIALOG + 1, f) : 0;
    int failed = !text || ferror(f);
    fclose(f);
    if (failed || n > LISTEN_MAX_DIALOG) {
        fprintf(stderr, "%s: %s: %s\n", program, path,
                !text    ? "out of memory"
                : failed ? "read error"
                         : "longer than 1 MiB");
        free(text);
        return NULL;
    }
    text[n] = '\0';
    return text;
}

void listen_phones_free(listen_phones *p)
{
    if (!p)
        return;
    free(p->items);
    memset(p, 0, sizeof *p);
}

/* Appends a phone; 0, or 1 after a message. */
static int push_phone(const listener *l, listen_phones *out, double start, double end,
                      uint32_t phoneme, const char *name)
{
    if (out->count == out->capacity) {
        size_t c = out->capacity ? 2 * out->capacity : 64;
        listen_phone *p = realloc(out->items, c * sizeof *p);
        if (!p)
            return fail_out_of_memory(l);
        out->items = p;
        out->capacity = c;
    }
    listen_phone *p = &out->items[out->count++];
    p->start = start;
    p->end = end;
    p->phoneme = phoneme;
    snprintf(p->name, sizeof p->name, "%s", name);
    return 0;
}

/* The library's phoneme of a recognised phone, or FM_PHONEME_SIL for silence, fillers (+NSN+,
 * +SPN+, ...) and anything unknown. */
static uint32_t phone_phoneme(const char *phone)
{
    uint32_t id = FM_PHONEME_SIL;
    fm_error err;
    if (phone[0] == '+' || phone[0] == '<' || fm_phoneme_find(phone, &id, NULL, &err) != FM_OK)
        return FM_PHONEME_SIL;
    return id;
}

/* Converts n float samples to the int16 PocketSphinx takes, into l->pcm. 0, or 1 after a
 * message. */
static int to_pcm(listener *l, const float *samples, size_t n)
{
    if (n > l->pcm_capacity) {
        short *p = realloc(l->pcm, n * sizeof *p);
        if (!p)
            return fail_out_of_memory(l);
        l->pcm = p;
        l->pcm_capacity = n;
    }
    for (size_t i = 0; i < n; i++) {
        float v = samples[i] * 32767.0f;
        v = v > 32767.0f ? 32767.0f : v < -32768.0f ? -32768.0f : v;
        l->pcm[i] = (short)lrintf(v);
    }
    return 0;
}

/* Decodes the whole of the samples with the search already set. 0, or 1 after a message. */
static int decode_whole(listener *l, const float *samples, size_t n)
{
    if (to_pcm(l, samples, n) != 0)
        return 1;
    if (ps_start_utt(l->ps) < 0)
        return fail(l, "PocketSphinx could not start listening");
    /* One block marked as the full utterance: its cepstral mean is that of the whole file. */
    int r = n ? ps_process_raw(l->ps, l->pcm, n, FALSE, TRUE) : 0;
    if (ps_end_utt(l->ps) < 0 || r < 0)
        return fail(l, "PocketSphinx failed to decode the audio");
    return 0;
}

/* The segments of the current hypothesis as phones (silence and fillers skipped; a "ph_"
 * prefix taken off), those ending at or before frame `before` (INT32_MAX: all) and starting at
 * or after `from`. Returns 0, or 1 after a message. */
static int collect(const listener *l, int from, int before, int *last_end, listen_phones *out)
{
    for (ps_seg_t *seg = ps_seg_iter(l->ps); seg; seg = ps_seg_next(seg)) {
        int sf, ef;
        ps_seg_frames(seg, &sf, &ef);
        const char *word = ps_seg_word(seg);
        if (!word || sf < from || ef + 1 > before)
            continue;
        if (last_end)
            *last_end = ef + 1;
        if (strncmp(word, PHONE_WORD_PREFIX, strlen(PHONE_WORD_PREFIX)) == 0)
            word += strlen(PHONE_WORD_PREFIX);
        uint32_t phoneme = phone_phoneme(word);
        if (phoneme == FM_PHONEME_SIL)
            continue;
        if (push_phone(l, out, (double)sf / FRAME_RATE, (double)(ef + 1) / FRAME_RATE, phoneme,
                       word) != 0) {
            ps_seg_free(seg);
            return 1;
        }
    }
    return 0;
}

static int check_idle(const listener *l, const char *function)
{
    if (!l)
        return 1;
    if (l->streaming) {
        fprintf(stderr, "%s: %s while streaming (call listen_stream_end first)\n", l->program,
                function);
        return 1;
    }
    return 0;
}

static double on_frame(double t) { return floor(t * FRAME_RATE + 0.5) / FRAME_RATE; }

static int is_bilabial(uint32_t phoneme)
{
    const char *name = fm_phoneme_name(phoneme);
    return name && (strcmp(name, "P") == 0 || strcmp(name, "B") == 0 || strcmp(name, "M") == 0);
}

/* A lip closure shorter than CLOSURE_MIN grows into its neighbours, half on each side, each
 * neighbour keeping NEIGHBOUR_MIN. The aligner's frames start a stop at its burst more often
 * than at its silent closure, and a 30 ms bilabial is too short for the face's coarticulation
 * to bring the lips together. */
static void widen_closures(listen_phones *p)
{
    for (size_t i = 0; i < p->count; i++) {
        listen_phone *c = &p->items[i];
        double need = CLOSURE_MIN - (c->end - c->start);
        if (!is_bilabial(c->phoneme) || need <= 0.0)
            continue;
        double before = need / 2.0, after = need / 2.0;
        if (i > 0 && p->items[i - 1].end > c->start - before) {
            listen_phone *b = &p->items[i - 1];
            double room = b->end - b->start - NEIGHBOUR_MIN;
            double take = before - (c->start - b->end);
            take = take < room ? take : room;
            if (take > 0.0)
                b->end -= take;
            before = c->start - b->end;
        }
        if (i + 1 < p->count && p->items[i + 1].start < c->end + after) {
            listen_phone *a = &p->items[i + 1];
            double room = a->end - a->start - NEIGHBOUR_MIN;
            double take = after - (a->start - c->end);
            take = take < room ? take : room;
            if (take > 0.0)
                a->start += take;
            after = a->start - c->end;
        }
        c->start -= before > 0.0 ? before : 0.0;
        c->end += after > 0.0 ? after : 0.0;
        if (c->start < 0.0)
            c->start = 0.0;
        /* Back on the frame grid, as every other time is, so that files keep their order
         * when written with the frames' two decimals. */
        c->start = on_frame(c->start);
        c->end = on_frame(c->end);
        if (i > 0)
            p->items[i - 1].end = on_frame(p->items[i - 1].end);
        if (i + 1 < p->count)
            p->items[i + 1].start = on_frame(p->items[i + 1].start);
    }
}

int listen_recognise(listener *l, const float *samples, size_t n, listen_phones *out)
{
    if (check_idle(l, "listen_recognise") != 0 || !out || (!samples && n))
        return 1;
    out->count = 0;
    if (ps_set_search(l->ps, ALLPHONE) != 0)
        return fail(l, "PocketSphinx could not switch to phone recognition");
    if (decode_whole(l, samples, n) != 0 || collect(l, 0, INT32_MAX, NULL, out) != 0)
        return 1;
    widen_closures(out);
    return 0;
}

/* ---------------------------------------------------------------------------------------------
 * Forced alignment. Each phone is a dictionary word ("ph_B"), and the transcript becomes a
 * grammar: optional silence, then each word's pronunciations side by side, optional silence
 * between words and at the end. The grammar's best path through the audio times each phone. */

typedef struct pronunciation {
    char phones[MAX_WORD * 4]; /* "B AA B" */
    size_t count;
} pronunciation;

typedef struct word {
    pronunciation alt[MAX_ALTERNATIVES];
    size_t alt_count;
} word;

static size_t count_phones(const char *s)
{
    size_t n = 0;
    for (const char *p = s; *p;) {
        while (*p == ' ')
            p++;
        if (!*p)
            break;
        n++;
        while (*p && *p != ' ')
            p++;
    }
    return n;
}

/* The next word of the transcript from *p into w (lower case), moving *p past it; 0 when
 * there is none left, -1 when it is too long. */
static int next_word(const char **p, char w[MAX_WORD])
{
    const unsigned char *s = (const unsigned char *)*p;
    /* Letters, digits, apostrophes inside a word and any byte of a UTF-8 sequence. */
#define WORD_BYTE(c) (isalnum(c) || (c) == '\'' || (c) >= 0x80)
    while (*s && !WORD_BYTE(*s))
        s++;
    size_t n = 0;
    while (*s && WORD_BYTE(*s)) {
        if (n + 1 >= MAX_WORD)
            return -1;
        w[n++] = (char)tolower(*s);
        s++;
    }
#undef WORD_BYTE
    /* Apostrophes around a word are quotes, not part of it ('hello'). */
    while (n > 0 && w[n - 1] == '\'')
        n--;
    size_t lead = 0;
    while (lead < n && w[lead] == '\'')
        lead++;
    memmove(w, w + lead, n - lead);
    w[n - lead] = '\0';
    *p = (const char *)s;
    if (n - lead == 0)
        return *s ? next_word(p, w) : 0;
    return 1;
}

#ifdef LISTEN_ESPEAK
/* The phoneme mnemonics espeak-ng gives the word ("f_r_'u:_m_i@_s") into text (size bytes).
 * espeak-ng hangs when it is started again after espeak_Terminate in the same process (as
 * speak.c does after each synthesis), so a child process, with a state of its own, asks it.
 * 0, or 1 after a message. */
static int espeak_mnemonics(const listener *l, const char *w, char *text, size_t size)
{
    int fd[2];
    if (pipe(fd) != 0)
        return fail(l, "cannot start espeak-ng (no pipe)");
    fflush(NULL); /* nothing buffered is written twice */
    pid_t child = fork();
    if (child < 0) {
        close(fd[0]);
        close(fd[1]);
        return fail(l, "cannot start espeak-ng (fork failed)");
    }
    if (child == 0) {
        close(fd[0]);
        int ok =
            espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, NULL, espeakINITIALIZE_DONT_EXIT) > 0 &&
            espeak_SetVoiceByName("en-us") == EE_OK;
        const void *rest = w;
        while (ok && rest) {
            /* '_' between phonemes, mnemonics as in phoneme events. */
            const char *phones = espeak_TextToPhonemes(&rest, espeakCHARS_UTF8, '_' << 8);
            size_t n = phones ? strlen(phones) : 0;
            ok = !phones || (write(fd[1], phones, n) == (ssize_t)n && write(fd[1], " ", 1) == 1);
        }
        _exit(ok ? 0 : 1);
    }
    close(fd[1]);
    size_t used = 0;
    for (ssize_t got; used + 1 < size && (got = read(fd[0], text + used, size - 1 - used)) > 0;)
        used += (size_t)got;
    text[used] = '\0';
    close(fd[0]);
    int status = 0;
    if (waitpid(child, &status, 0) != child || !WIFEXITED(status) || WEXITSTATUS(status) != 0)
        return fail(l, "espeak-ng could not spell a word (is espeak-ng-data installed?)");
    return 0;
}

/* The word's phones as espeak-ng would speak it, into pr. 0, or 1 after a message. */
static int espeak_pronunciation(const listener *l, const char *w, pronunciation *pr)
{
    char text[MAX_WORD * 8];
    if (espeak_mnemonics(l, w, text, sizeof text) != 0)
        return 1;
    pr->phones[0] = '\0';
    pr->count = 0;
    size_t used = 0;
    for (char *p = text; *p;) {
        /* Stress and syllable marks are not part of a mnemonic. */
        while (*p && strchr("_ '\x2c%=", *p))
            p++;
        size_t len = strcspn(p, "_ '\x2c%=");
        if (len == 0)
            break;
        char mnemonic[16];
        snprintf(mnemonic, sizeof mnemonic, "%.*s", (int)len, p);
        p += len;
        uint32_t id;
        fm_error err;
        if (fm_phoneme_from_espeak(mnemonic, &id, &err) != FM_OK || id == FM_PHONEME_SIL)
            continue; /* a mnemonic with no phoneme of its own */
        int k = snprintf(pr->phones + used, sizeof pr->phones - used, "%s%s", used ? " " : "",
                         fm_phoneme_name(id));
        if (k < 0 || (size_t)k >= sizeof pr->phones - used)
            break;
        used += (size_t)k;
        pr->count++;
    }
    return 0;
}
#endif

/* The word's pronunciations from the dictionary ("w", "w(2)", ...), or espeak-ng's. 0, or 1
 * after a message. */
static int pronounce(listener *l, const char *w, word *out, size_t *unknown)
{
    out->alt_count = 0;
    for (int k = 1; k <= MAX_ALTERNATIVES; k++) {
        char key[MAX_WORD + 8];
        if (k == 1)
            snprintf(key, sizeof key, "%s", w);
        else
            snprintf(key, sizeof key, "%s(%d)", w, k);
        char *phones = ps_lookup_word(l->ps, key);
        if (!phones)
            break;
        pronunciation *pr = &out->alt[out->alt_count++];
        snprintf(pr->phones, sizeof pr->phones, "%s", phones);
        pr->count = count_phones(pr->phones);
        free(phones);
    }
    if (out->alt_count > 0)
        return 0;
#ifdef LISTEN_ESPEAK
    if (espeak_pronunciation(l, w, &out->alt[0]) != 0)
        return 1;
    if (out->alt[0].count > 0) {
        out->alt_count = 1;
        (*unknown)++;
        return 0;
    }
    fprintf(stderr, "%s: the word '%s' is neither in the dictionary nor spoken by espeak-ng\n",
            l->program, w);
#else
    (void)unknown;
    fprintf(stderr, "%s: the word '%s' is not in the dictionary (built without espeak-ng)\n",
            l->program, w);
#endif
    return 1;
}

/* The grammar of the words (see above) for the decoder; NULL after a message. */
static fsg_model_t *build_grammar(listener *l, const word *words, size_t count)
{
    /* States: per word a boundary and the state after its optional silence, plus each
     * pronunciation's inner states; then the last boundary and the end. */
    int32 states = 2;
    for (size_t i = 0; i < count; i++) {
        states += 2;
        for (size_t a = 0; a < words[i].alt_count; a++)
            states += words[i].alt[a].count > 1 ? (int32)words[i].alt[a].count - 1 : 0;
    }
    fsg_model_t *fsg = fsg_model_init(ALIGN, l->logmath, l->lw, states);
    if (!fsg) {
        fail_out_of_memory(l);
        return NULL;
    }
    int32 sil = fsg_model_word_add(fsg, SILENCE_WORD);
    int32 p_sil = (int32)(logmath_log(l->logmath, SILENCE_PROBABILITY) * l->lw);
    int32 p_skip = (int32)(logmath_log(l->logmath, 1.0 - SILENCE_PROBABILITY) * l->lw);
    int32 boundary = 0, next_free = 0;
    for (size_t i = 0; i <= count; i++) {
        int32 after_silence = boundary + 1;
        next_free = boundary + 2;
        fsg_model_trans_add(fsg, boundary, after_silence, p_sil, sil);
        fsg_model_null_trans_add(fsg, boundary, after_silence, p_skip);
        if (i == count)
            break;
        /* The next boundary comes after this word's inner states. */
        int32 inner = 0;
        for (size_t a = 0; a < words[i].alt_count; a++)
            inner += words[i].alt[a].count > 1 ? (int32)words[i].alt[a].count - 1 : 0;
        int32 end = next_free + inner;
        for (size_t a = 0; a < words[i].alt_count; a++) {
            const pronunciation *pr = &words[i].alt[a];
            if (pr->count == 0) {
                fsg_model_null_trans_add(fsg, after_silence, end, 0);
                continue;
            }
            int32 from = after_silence;
            size_t k = 0;
            for (const char *p = pr->phones; *p;) {
                while (*p == ' ')
                    p++;
                if (!*p)
                    break;
                char name[16] = PHONE_WORD_PREFIX;
                size_t len = strcspn(p, " ");
                size_t base = strlen(PHONE_WORD_PREFIX);
                if (len >= sizeof name - base)
                    len = sizeof name - base - 1;
                memcpy(name + base, p, len);
                name[base + len] = '\0';
                p += strcspn(p, " ");
                k++;
                int32 to = k == pr->count ? end : next_free++;
                fsg_model_trans_add(fsg, from, to, 0, fsg_model_word_add(fsg, name));
                from = to;
            }
        }
        boundary = end;
    }
    fsg->start_state = 0;
    fsg->final_state = boundary + 1;
    return fsg;
}

int listen_align(listener *l, const float *samples, size_t n, const char *transcript,
                 listen_phones *out, size_t *out_unknown)
{
    if (check_idle(l, "listen_align") != 0 || !out || !transcript || (!samples && n))
        return 1;
    out->count = 0;
    size_t unknown = 0, count = 0, capacity = 0;
    word *words = NULL;
    int status = 1;
    char w[MAX_WORD];
    const char *p = transcript;
    for (int r; (r = next_word(&p, w)) != 0;) {
        if (r < 0) {
            fprintf(stderr, "%s: a word of the transcript is longer than %d bytes\n", l->program,
                    MAX_WORD - 1);
            goto done;
        }
        if (count == capacity) {
            size_t c = capacity ? 2 * capacity : 16;
            word *grown = realloc(words, c * sizeof *grown);
            if (!grown) {
                fail_out_of_memory(l);
                goto done;
            }
            words = grown;
            capacity = c;
        }
        if (pronounce(l, w, &words[count], &unknown) != 0)
            goto done;
        count++;
    }
    if (count == 0) {
        fail(l, "the transcript has no words");
        goto done;
    }
    fsg_model_t *fsg = build_grammar(l, words, count);
    if (!fsg)
        goto done;
    /* The grammar is narrow, so its beams can be wide: the right path is rarely the best at
     * every frame. The allphone search keeps the beams it was made with. */
    cmd_ln_set_float_r(l->config, "-beam", ALIGN_BEAM);
    cmd_ln_set_float_r(l->config, "-pbeam", ALIGN_BEAM);
    cmd_ln_set_float_r(l->config, "-wbeam", ALIGN_BEAM);
    /* The decoder keeps its own reference to the grammar. */
    int set = ps_set_fsg(l->ps, ALIGN, fsg);
    fsg_model_free(fsg);
    if (set != 0 || ps_set_search(l->ps, ALIGN) != 0) {
        fail(l, "PocketSphinx refused the transcript's grammar");
        goto done;
    }
    if (decode_whole(l, samples, n) != 0)
        goto done;
    int32 score;
    if (!ps_get_hyp(l->ps, &score)) {
        fail(l, "the transcript could not be aligned with the audio (is it the right one?)");
        goto done;
    }
    if (collect(l, 0, INT32_MAX, NULL, out) != 0)
        goto done;
    widen_closures(out);
    if (out_unknown)
        *out_unknown = unknown;
    status = 0;
done:
    free(words);
    return status;
}

/* ---------------------------------------------------------------------------------------------
 * Streaming: allphone fed chunk by chunk. A phone is given out once its end lies more than
 * LISTEN_STREAM_MARGIN before the audio heard so far: by then the best path rarely changes
 * it. */

int listen_stream_begin(listener *l)
{
    if (check_idle(l, "listen_stream_begin") != 0)
        return 1;
    if (ps_set_search(l->ps, ALLPHONE) != 0)
        return fail(l, "PocketSphinx could not switch to phone recognition");
    if (ps_start_utt(l->ps) < 0)
        return fail(l, "PocketSphinx could not start listening");
    l->streaming = 1;
    l->stream_samples = 0;
    l->settled_frames = 0;
    l->latency_sum = l->latency_max = 0.0;
    l->latency_count = 0;
    return 0;
}

/* Gives out the phones settled before frame `before`, noting their latency against the audio
 * heard so far. */
static int settle(listener *l, int before, listen_phones *out)
{
    size_t first = out->count;
    int last_end = l->settled_frames;
    if (collect(l, l->settled_frames, before, &last_end, out) != 0)
        return 1;
    l->settled_frames = last_end;
    double heard = (double)l->stream_samples / LISTEN_RATE;
    for (size_t i = first; i < out->count; i++) {
        double latency = heard - out->items[i].end;
        l->latency_sum += latency;
        l->latency_max = fmax(l->latency_max, latency);
        l->latency_count++;
    }
    return 0;
}

int listen_stream_feed(listener *l, const float *chunk, size_t n, listen_phones *out)
{
    if (!l || !out || (!chunk && n))
        return 1;
    if (!l->streaming)
        return fail(l, "listen_stream_feed before listen_stream_begin");
    if (n == 0)
        return 0;
    if (to_pcm(l, chunk, n) != 0)
        return 1;
    if (ps_process_raw(l->ps, l->pcm, n, FALSE, FALSE) < 0)
        return fail(l, "PocketSphinx failed to decode the audio");
    l->stream_samples += n;
    int heard = (int)(l->stream_samples * FRAME_RATE / LISTEN_RATE);
    int before = heard - (int)lround(LISTEN_STREAM_MARGIN * FRAME_RATE);
    return before > l->settled_frames ? settle(l, before, out) : 0;
}

int listen_stream_end(listener *l, listen_phones *out)
{
    if (!l || !out)
        return 1;
    if (!l->streaming)
        return fail(l, "listen_stream_end before listen_stream_begin");
    l->streaming = 0;
    if (ps_end_utt(l->ps) < 0)
        return fail(l, "PocketSphinx failed to finish decoding the audio");
    return settle(l, INT32_MAX, out);
}

int listen_stream_latency(const listener *l, double *mean, double *max)
{
    if (!l || !mean || !max)
        return 1;
    *mean = l->latency_count ? l->latency_sum / (double)l->latency_count : 0.0;
    *max = l->latency_max;
    return 0;
}

/* ---------------------------------------------------------------------------------------------
 * Rhubarb's mouth shapes. */

char listen_rhubarb_shape(uint32_t phoneme)
{
    const char *n = fm_phoneme_name(phoneme);
    if (!n || phoneme == FM_PHONEME_SIL)
        return 'X';
    static const struct {
        const char *phones;
        char shape;
    } SHAPES[] = {
        {" P B M ", 'A'},   {" EH AE EY ", 'C'}, {" AA AH AY AW ", 'D'}, {" AO ER OY UH ", 'E'},
        {" UW OW W ", 'F'}, {" F V ", 'G'},      {" L ", 'H'},
    };
    char key[8];
    snprintf(key, sizeof key, " %s ", n);
    for (size_t i = 0; i < sizeof SHAPES / sizeof SHAPES[0]; i++)
        if (strstr(SHAPES[i].phones, key))
            return SHAPES[i].shape;
    return 'B'; /* the other consonants and IY: teeth together, lips slightly open */
}

/* ---------------------------------------------------------------------------------------------
 * Files, each written all or nothing (cli.h). */

int listen_write_tsv(const char *program, const char *path, const listen_phones *p,
                     const char *source)
{
    char temp[CLI_PATH_SIZE];
    FILE *f = cli_temp_open(program, path, temp);
    if (!f)
        return 1;
    int ok =
        fprintf(f, "# phonemes heard by PocketSphinx in %s\n# start\tend\tphoneme\n", source) > 0;
    for (size_t i = 0; ok && i < p->count; i++)
        ok = fprintf(f, "%.3f\t%.3f\t%s\n", p->items[i].start, p->items[i].end,
                     fm_phoneme_name(p->items[i].phoneme)) > 0;
    return cli_temp_finish(program, f, temp, path, ok) != 0;
}

/* Appends a cue unless it keeps the shape of the one before. 0, or 1 when out of memory. */
static int push_cue(listen_cues *c, double start, char shape)
{
    if (c->count > 0 && c->items[c->count - 1].shape == shape)
        return 0;
    if (c->count > 0 && c->items[c->count - 1].start >= start - 1e-9) {
        c->items[c->count - 1].shape = shape; /* a cue of no length: the later shape wins */
        return 0;
    }
    if (c->count == c->capacity) {
        size_t n = c->capacity ? 2 * c->capacity : 64;
        listen_cue *grown = realloc(c->items, n * sizeof *grown);
        if (!grown)
            return 1;
        c->items = grown;
        c->capacity = n;
    }
    c->items[c->count].start = start;
    c->items[c->count].shape = shape;
    c->count++;
    return 0;
}

int listen_rhubarb_cues(const char *program, const listen_phones *p, listen_cues *out)
{
    out->count = 0;
    int failed = push_cue(out, 0.0, 'X');
    double end = 0.0;
    for (size_t i = 0; i < p->count && !failed; i++) {
        const listen_phone *ph = &p->items[i];
        if (ph->start > end + 1e-6)
            failed |= push_cue(out, end, 'X'); /* the rest between words */
        failed |= push_cue(out, ph->start, listen_rhubarb_shape(ph->phoneme));
        end = ph->end;
    }
    /* Rhubarb ends with the mouth at rest; a cue of its own even when the shape before is X. */
    if (!failed && (out->count == 1 || out->items[out->count - 1].shape != 'X' ||
                    out->items[out->count - 1].start < end - 1e-6)) {
        if (out->items[out->count - 1].shape == 'X')
            out->items[out->count - 1].shape = '-'; /* keep it apart from the final X */
        failed |= push_cue(out, end, 'X');
        if (out->count >= 2 && out->items[out->count - 2].shape == '-')
            out->items[out->count - 2].shape = 'X';
    }
    if (failed) {
        fprintf(stderr, "%s: out of memory\n", program);
        return 1;
    }
    return 0;
}

void listen_cues_free(listen_cues *c)
{
    if (!c)
        return;
    free(c->items);
    memset(c, 0, sizeof *c);
}

int listen_write_rhubarb_tsv(const char *program, const char *path, const listen_cues *c)
{
    char temp[CLI_PATH_SIZE];
    FILE *f = cli_temp_open(program, path, temp);
    if (!f)
        return 1;
    int ok = 1;
    for (size_t i = 0; ok && i < c->count; i++)
        ok = fprintf(f, "%.2f\t%c\n", c->items[i].start, c->items[i].shape) > 0;
    return cli_temp_finish(program, f, temp, path, ok) != 0;
}

int listen_write_rhubarb_json(const char *program, const char *path, const listen_cues *c,
                              const char *sound_file, double duration)
{
    char temp[CLI_PATH_SIZE];
    FILE *f = cli_temp_open(program, path, temp);
    if (!f)
        return 1;
    int ok = fputs("{\n  \"metadata\": {\n    \"soundFile\": \"", f) >= 0;
    for (const unsigned char *s = (const unsigned char *)sound_file; ok && *s; s++) {
        if (*s == '"' || *s == '\\')
            ok = fprintf(f, "\\%c", *s) > 0;
        else if (*s < 0x20)
            ok = fprintf(f, "\\u%04x", *s) > 0;
        else
            ok = fputc(*s, f) != EOF;
    }
    /* The last cue (the final rest) lasts to the end of the audio. */
    double last_end = c->count ? c->items[c->count - 1].start : 0.0;
    if (duration < last_end + 0.01)
        duration = last_end + 0.01;
    ok = ok && fprintf(f, "\",\n    \"duration\": %.2f\n  },\n  \"mouthCues\": [\n", duration) > 0;
    for (size_t i = 0; ok && i < c->count; i++) {
        double end = i + 1 < c->count ? c->items[i + 1].start : duration;
        ok = fprintf(f, "    { \"start\": %.2f, \"end\": %.2f, \"value\": \"%c\" }%s\n",
                     c->items[i].start, end, c->items[i].shape, i + 1 < c->count ? "," : "") > 0;
    }
    ok = ok && fputs("  ]\n}\n", f) >= 0;
    return cli_temp_finish(program, f, temp, path, ok) != 0;
}
