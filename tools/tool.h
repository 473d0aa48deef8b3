/* The facemuscle command-line tool: what its subcommands share.
 *
 * Conventions: exit status 0 on success, 1 on a failure, 2 on bad usage; errors go to stderr as
 * "facemuscle SUB: what went wrong"; --help goes to stdout; --quiet silences everything but
 * errors and the output asked for; "-" is stdin for an input and stdout for -o. Files are
 * written all or nothing (a temporary file beside the target, renamed over it). */
#ifndef TOOL_H
#define TOOL_H

#include <facemuscle/facemuscle.h>

#include <stddef.h>
#include <stdio.h>

#include "canvas.h"
#include "cli.h"

#define TOOL_PATH_SIZE CLI_PATH_SIZE
#define TOOL_MAX_INPUTS 64

/* Status codes of every subcommand. */
enum { TOOL_OK = 0, TOOL_FAIL = 1, TOOL_USAGE = 2 };

/* ---- Messages (facemuscle.c) ---- */

/* "facemuscle SUB: ..." to stderr. Returns TOOL_FAIL, so `return tool_error(...)` reads well. */
int tool_error(const char *sub, const char *format, ...);
/* The same and "Try 'facemuscle SUB --help'.": returns TOOL_USAGE. */
int tool_usage(const char *sub, const char *format, ...);
/* "facemuscle SUB: ..." to stderr unless quiet. */
void tool_note(const char *sub, int quiet, const char *format, ...);
/* Seconds on a monotonic clock. */
double tool_now(void);

/* ---- Shared options (facemuscle.c) ----
 * Each subcommand walks its arguments and hands every option to tool_option first, which takes
 * the ones all picture-making subcommands share. */

/* An input to set on the face before a frame: an expression's weight, an AU's value. */
typedef struct tool_input {
    int is_action_unit;
    char name[64];
    float value;
} tool_input;

typedef struct tool_options {
    const char *sub;
    int quiet;
    const char *output;                 /* -o; NULL when not given */
    const char *mesh, *landmarks, *rig; /* the face: NULL for the built-in one */
    unsigned detail;                    /* of the built-in face, 1..3 (default 2) */
    int width, height;                  /* --size (default 640x360) */
    tool_input inputs[TOOL_MAX_INPUTS]; /* --expression and --au, in order */
    int input_count;
} tool_options;

/* Which shared options a subcommand takes (TOOL_TAKES_* bits); --quiet and -o always. */
enum {
    TOOL_TAKES_FACE = 1,   /* --mesh, --landmarks, --rig, --detail */
    TOOL_TAKES_INPUTS = 2, /* --expression NAME=W, --au NAME=V */
    TOOL_TAKES_SIZE = 4    /* --size WxH */
};

void tool_options_init(tool_options *o, const char *sub);

/* The value of option argv[*i] ("--name value" or "--name=value"): NULL after a usage message
 * when it has none. *i moves past what was used. */
const char *tool_value(const tool_options *o, int argc, char **argv, int *i);

/* The option name of argv[i] without any "=value" ("--size=3x2" -> "--size"), in buf. */
const char *tool_option_name(const char *arg, char *buf, size_t size);

/* Takes argv[*i] if it is a shared option among `takes`: returns 1 (taken), 0 (not one of
 * them), or TOOL_USAGE after a message. */
int tool_option(tool_options *o, unsigned takes, int argc, char **argv, int *i);

/* A subcommand's own option: a flag sets *flag to 1, an option with a value stores it in *value. */
typedef struct tool_own_option {
    const char *name;
    int *flag;          /* a flag, or NULL */
    const char **value; /* an option with a value, or NULL */
} tool_own_option;

/* Walks a subcommand's arguments: the shared options among `takes` (tool_option), its own ones
 * (`own`, ended by a NULL name; may be NULL) and its one operand, into *operand (`what` names it
 * in "one file at a time"). With operand NULL (no operand) anything else is an unknown argument.
 * Returns 0 or TOOL_USAGE after a message. */
int tool_parse_args(tool_options *o, unsigned takes, const tool_own_option *own, int argc,
                    char **argv, const char **operand, const char *what);

/* After all options: checks that they go together (--mesh with --landmarks, not with --rig).
 * Returns 0 or TOOL_USAGE after a message. */
int tool_options_check(const tool_options *o);

/* ---- The face to work on (face_source.c) ---- */

typedef struct tool_face {
    fm_rig *rig;                 /* owned (NULL: the face owns the default rig) */
    fm_expressions *expressions; /* owned, or NULL */
    fm_phonemes *phonemes;       /* owned, or NULL */
    fm_face *face;
    const fm_mesh *mesh;        /* the rig's */
    const fm_phonemes *visemes; /* the face's visemes (owned here or by the face) */
    const fm_expressions *expression_set;
    uint32_t vertex_count;
    fm_rig_report report; /* scale 0 when the rig has no face frame (a loaded rig) */
} tool_face;

/* Opens the face the options name: the built-in face (the ready face), --mesh with
 * --landmarks (prepared and rigged from its landmarks; the report goes to stderr unless
 * quiet), or --rig (a rig file, "-" for stdin). Then sets the --expression and --au inputs.
 * Returns 0, or TOOL_FAIL / TOOL_USAGE (an unknown expression or AU) after a message, with
 * nothing to close. */
int tool_face_open(const tool_options *o, tool_face *f);
/* Sets the options' inputs on the face (after fm_face_reset). 0, or TOOL_USAGE after a message. */
int tool_face_apply_inputs(const tool_options *o, tool_face *f);
void tool_face_close(tool_face *f);

/* Rigs the OBJ file `mesh_path` from `landmarks` (a landmarks file, or "mediapipe"): loads,
 * prepares and rigs it, and makes the built-in expressions (*ex) and default visemes (*ph) over
 * the rig unless ex / ph are NULL. Returns FM_OK or the library's error in err, with nothing to
 * destroy; *info_out (may be NULL) gets what the preparation did. */
fm_result tool_rig_mesh(const char *mesh_path, const char *landmarks, fm_rig **rig,
                        fm_expressions **ex, fm_phonemes **ph, fm_mesh_prepare_info *info_out,
                        fm_error *err);

/* Loads the rig file `path`, or for "-" parses `text` (stdin, read by the caller). */
fm_result tool_load_rig(const char *path, const char *text, size_t size, fm_rig **rig,
                        fm_expressions **ex, fm_phonemes **ph, fm_error *err);

/* Prints the names of the face's expressions to stderr after "the ones it has are:". */
void tool_list_expressions(const fm_expressions *ex);

/* ---- Files (output.c) ---- */

/* Reads a whole file, or stdin for "-", into a NUL-terminated buffer (free it). Returns 0, or
 * TOOL_FAIL after a message. */
int tool_read_all(const char *sub, const char *path, char **text, size_t *size);

/* The one file that info and check read (they write to stdout): refuses none and -o, then reads
 * it. 0 with the text (free it), its size and its name in messages ("<stdin>" for "-"), or
 * TOOL_USAGE / TOOL_FAIL after a message. `verb` says what is done to it ("check"). */
int tool_read_operand(const tool_options *o, const char *path, const char *verb, char **text,
                      size_t *size, const char **name);

/* Writes the canvas as PNG to path, or to stdout for "-". 0 or TOOL_FAIL after a message. */
int tool_write_png(const char *sub, const char *path, const canvas *c);

/* Copies a file's bytes to stdout. 0 or TOOL_FAIL after a message. */
int tool_copy_to_stdout(const char *sub, const char *path);

/* A fresh folder for scratch files (under $TMPDIR or /tmp), and its removal with its files. */
int tool_scratch_dir(const char *sub, char dir[TOOL_PATH_SIZE]);
void tool_scratch_remove(const char *dir);

/* The MP4 file `path` (written all or nothing) made by ffmpeg of frame-%05d.png in `folder` and
 * the audio file (may be NULL); see cli_encode_mp4. 0 or TOOL_FAIL after a message. */
int tool_write_mp4(const char *sub, const char *ffmpeg, const char *folder, int fps,
                   const char *audio, const char *path);

/* ---- Drawing (picture.c): the wire-frame views of the examples ---- */

typedef struct tool_picture tool_picture;

/* A picture maker for the face at the options' size. NULL after a message. */
tool_picture *tool_picture_open(const tool_options *o, const tool_face *f);
/* Evaluates the face as it is and draws it; the canvas stays valid until the next draw. */
const canvas *tool_picture_draw(tool_picture *p, const tool_face *f);
void tool_picture_close(tool_picture *p);

/* ---- Content detection (file_kind.c) ---- */

typedef enum tool_kind {
    TOOL_KIND_UNKNOWN = 0,
    TOOL_KIND_OBJ,
    TOOL_KIND_RIG,
    TOOL_KIND_LANDMARKS,
    TOOL_KIND_TRACK_TSV,
    TOOL_KIND_TRACK_RHUBARB_TSV,
    TOOL_KIND_TRACK_RHUBARB_JSON,
    TOOL_KIND_GLTF /* glTF 2.0: a GLB, or JSON with "asset" */
} tool_kind;

/* What the text holds, from its content (the path's extension only breaks a tie). */
tool_kind tool_detect(const char *path, const char *text, size_t size);
const char *tool_kind_name(tool_kind kind);
/* Loads a glTF file's first mesh and its morph targets as shape muscles (fm_gltf_load), or for
 * "-" parses `text` (stdin, read by the caller). */
fm_result tool_load_gltf(const char *path, const char *text, size_t size, fm_mesh **mesh,
                         fm_muscles **shapes, fm_error *err);
/* The fm_track_format of a track kind, or FM_TRACK_FORMAT_NONE. */
int32_t tool_track_format(tool_kind kind);

/* Loads a track file (format from its content) over `visemes`. 0 or TOOL_FAIL after a message. */
int tool_load_track(const char *sub, const char *path, const fm_phonemes *visemes, fm_track **out);
/* The same from text in memory; name is used in messages (and its extension breaks a tie). */
int tool_parse_track(const char *sub, const char *name, const char *text, size_t size,
                     const fm_phonemes *visemes, fm_track **out);

/* ---- Landmarks files (landmarks.c): read by the tool itself, since the library reads them
 * only as part of preparing or rigging a mesh. ---- */

typedef struct tool_landmark {
    char name[64];
    long long vertex; /* -1 when the value was not a vertex index */
    unsigned line, column;
} tool_landmark;

typedef struct tool_landmarks {
    tool_landmark *items;
    unsigned count;
    unsigned line, column; /* of the "landmarks" member */
} tool_landmarks;

/* Parses a landmarks file. Returns FM_OK or FM_ERR_PARSE / FM_ERR_OUT_OF_MEMORY with
 * "name:line:column: ..." in err (the first problem; duplicates are kept, not refused). */
fm_result tool_landmarks_parse(const char *text, size_t size, const char *name, tool_landmarks *out,
                               fm_error *err);
void tool_landmarks_free(tool_landmarks *l);
/* The landmark names the library knows, and whether each one is required. */
extern const char *const TOOL_LANDMARK_NAMES[];
extern const int TOOL_LANDMARK_REQUIRED[];
extern const unsigned TOOL_LANDMARK_NAME_COUNT;
/* Whether the library knows a landmark of that name; whether the file gives one. */
int tool_landmark_known(const char *name);
int tool_landmarks_has(const tool_landmarks *l, const char *name);

/* ---- What a muscle moves (info.c, used by check.c too) ---- */

/* The end of a muscle's activation range that it is evaluated alone at: max, or min when that
 * is larger in size. */
float tool_muscle_end(const fm_muscle_desc *d);

/* Evaluates each muscle alone at its activation's end (max, or min when it is larger in size)
 * and counts the vertices that move; moved[m] for muscle m. 0, or -1 out of memory. */
int tool_count_moved(const fm_muscles *muscles, uint32_t *moved);

/* ---- The subcommands ---- */

int tool_info(int argc, char **argv);
int tool_render(int argc, char **argv);
int tool_animate(int argc, char **argv);
int tool_rig(int argc, char **argv);
int tool_say(int argc, char **argv);
int tool_sync(int argc, char **argv);
int tool_check(int argc, char **argv);
int tool_bake(int argc, char **argv);
int tool_solve(int argc, char **argv);

extern const char TOOL_HELP_INFO[], TOOL_HELP_RENDER[], TOOL_HELP_ANIMATE[], TOOL_HELP_RIG[],
    TOOL_HELP_SAY[], TOOL_HELP_SYNC[], TOOL_HELP_CHECK[], TOOL_HELP_BAKE[], TOOL_HELP_SOLVE[];

/* Prints argv[1..] help if it is -h/--help: returns 1 when it did. */
int tool_wants_help(int argc, char **argv, const char *help);

#endif
