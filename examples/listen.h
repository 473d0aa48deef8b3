/* Listening: the phonemes of recorded speech and their times, recognised by PocketSphinx, for
 * fm-sync and `facemuscle sync`. Optional, like espeak-ng for fm-say: the library never uses it.
 *
 * Audio comes in as mono float samples at LISTEN_RATE (fm_audio_load with that sample_rate).
 * Three ways to listen:
 *  - recognise: free phoneme recognition (PocketSphinx's allphone search with its phonetic
 *    language model), for speech without a transcript;
 *  - align: the phonemes of a transcript, timed against the audio (forced alignment: the
 *    transcript's words looked up in the CMU dictionary PocketSphinx ships, unknown words
 *    through espeak-ng's phonemes when fm-sync is built with it, optional silences between
 *    words), which is what a game's dialogue line with its script gets;
 *  - stream: recognise fed chunk by chunk (as from a microphone), giving each phoneme once it
 *    is settled, with its times, so a live track can play it.
 * Phonemes are the library's (fm_phoneme_find of the ARPAbet symbol); silence between words is
 * not returned (the face rests there). Recognised and aligned bilabials (P, B, M) shorter than
 * 100 ms grow into their neighbours to 100 ms: the recogniser often times a stop from its burst,
 * and a shorter closure does not bring the face's lips together. Messages go to stderr under the program's name; the
 * functions never exit. */
#ifndef LISTEN_H
#define LISTEN_H

#include <stddef.h>
#include <stdint.h>

#define LISTEN_RATE 16000 /* samples per second PocketSphinx's en-us model takes */

typedef struct listen_phone {
    double start, end; /* seconds from the first sample */
    uint32_t phoneme;  /* the library's id */
    char name[8];      /* the ARPAbet symbol as recognised ("B") */
} listen_phone;

typedef struct listen_phones {
    listen_phone *items;
    size_t count, capacity;
} listen_phones;

typedef struct listen_options {
    const char *model_dir;  /* the acoustic model; NULL: PocketSphinx's en-us */
    const char *dictionary; /* NULL: the model's cmudict-en-us.dict */
    const char *phone_lm;   /* NULL: the model's en-us-phone.lm.bin (recognise, stream) */
    int quiet;              /* 1: PocketSphinx logs nothing */
} listen_options;

typedef struct listener listener;

/* A listener with PocketSphinx set up (both searches). NULL after a message. */
listener *listen_create(const char *program, const listen_options *options);
void listen_destroy(listener *l);

/* Free recognition of n samples into *out (cleared first). 0, or 1 after a message. */
int listen_recognise(listener *l, const float *samples, size_t n, listen_phones *out);

/* The transcript's phonemes aligned to the n samples into *out (cleared first). Words are
 * split at blanks and punctuation (apostrophes kept: "don't"); a word neither the dictionary
 * nor espeak-ng knows fails with its name. *out_unknown (may be NULL) receives how many words
 * came from espeak-ng. 0, or 1 after a message. */
int listen_align(listener *l, const float *samples, size_t n, const char *transcript,
                 listen_phones *out, size_t *out_unknown);

/* Streaming recognition: begin, feed chunks of any size, end. Each call appends to *out the
 * phonemes that became final (their times no longer change), in order. 0, or 1 after a
 * message. */
int listen_stream_begin(listener *l);
int listen_stream_feed(listener *l, const float *chunk, size_t n, listen_phones *out);
int listen_stream_end(listener *l, listen_phones *out);

/* How long a stream waits before giving a phone out: it is final once it ends this many
 * seconds before the audio fed so far. */
#define LISTEN_STREAM_MARGIN 0.15

/* The latency of the stream so far (or of the last one): for each phone given out, the audio
 * fed by then minus the phone's end, in seconds; the mean and the largest into *mean and *max
 * (0 when none). The sound reaches the face that much after the phone ends, plus the time
 * the caller takes to feed a chunk. 0, or 1 for a NULL argument. */
int listen_stream_latency(const listener *l, double *mean, double *max);

void listen_phones_free(listen_phones *p);

/* The transcript in a dialog file (--dialog): its whole text, at most LISTEN_MAX_DIALOG bytes,
 * NUL-terminated (free it). NULL after a message under `program`'s name. */
#define LISTEN_MAX_DIALOG (1u << 20)
char *listen_read_dialog(const char *program, const char *path);

/* The Rhubarb Lip Sync mouth shape (A ... H, X for rest) of a library phoneme, so that fm-sync
 * can write Rhubarb's formats: A closed (P B M), B slightly open (most consonants, IY IH), C
 * open (EH AE EY), D wide (AA AH AY AW), E rounded (AO ER OY UH), F puckered (UW OW W), G (F
 * V), H (L), X for silence. */
char listen_rhubarb_shape(uint32_t phoneme);

/* Rhubarb's cues: each a start and a shape, lasting until the next one; the first at 0, the
 * last an X at the end of the speech (Rhubarb's own TSV and JSON files end so). */
typedef struct listen_cue {
    double start;
    char shape;
} listen_cue;

typedef struct listen_cues {
    listen_cue *items;
    size_t count, capacity;
} listen_cues;

/* The cues of the phones into *out (cleared first): rest (X) before, between and after them,
 * consecutive equal shapes merged. 0, or 1 after a message. */
int listen_rhubarb_cues(const char *program, const listen_phones *p, listen_cues *out);
void listen_cues_free(listen_cues *c);

/* The files fm-sync writes, each all or nothing; 0, or 1 after a message.
 * listen_write_tsv: the library's TSV track format ("start end phoneme"), `source` named in a
 * comment. listen_write_rhubarb_tsv: Rhubarb's TSV (lines of a start and a shape, a tab
 * between). listen_write_rhubarb_json: Rhubarb's JSON (metadata soundFile and duration;
 * mouthCues with start, end and value, the last ending at `duration`). */
int listen_write_tsv(const char *program, const char *path, const listen_phones *p,
                     const char *source);
int listen_write_rhubarb_tsv(const char *program, const char *path, const listen_cues *c);
int listen_write_rhubarb_json(const char *program, const char *path, const listen_cues *c,
                              const char *sound_file, double duration);

#endif
