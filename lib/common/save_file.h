/* How the file writers (OBJ, rig files) give their text: gathered in a buffer and handed to an
 * fm_write_fn, and saved to a path all or nothing. */
#ifndef FM_SAVE_FILE_H
#define FM_SAVE_FILE_H

#include <stdio.h>

#include "facemuscle/facemuscle.h"

#define FM_OUT_SIZE 4096
#define FM_OUT_PIECE 64 /* room kept free before appending one number */

/* Text on its way to a sink, in a buffer meant for the stack. After a failed write nothing
 * more is handed on and `failed` stays set, so a writer may go on and look at it at the end. */
typedef struct fm__out {
    fm_write_fn write;
    void *user;
    size_t used;
    int failed;
    char buf[FM_OUT_SIZE];
} fm__out;

void fm__out_init(fm__out *o, fm_write_fn write, void *user);

/* Hands what is gathered to the sink. Call it at the end. */
void fm__out_flush(fm__out *o);

static inline void fm__out_char(fm__out *o, char c)
{
    if (FM_OUT_SIZE - o->used < FM_OUT_PIECE)
        fm__out_flush(o);
    o->buf[o->used++] = c;
}

void fm__out_text(fm__out *o, const char *s);

/* The shortest text that reads back to the same float (fm__format_float). */
void fm__out_float(fm__out *o, float value);

void fm__out_uint(fm__out *o, uint64_t value);

/* The longest path a save handles, with its terminator (PATH_MAX on Linux). */
#define FM_SAVE_PATH_SIZE 4096

/* A file being saved, all or nothing. The target is `path` with its symbolic links followed
 * (a dangling link: the file it names, created). A regular target, or a new one, is written
 * under a temporary name beside it ("target.XXXXXX", created like fopen would: 0666 less the
 * umask; an existing file's permission bits and, where allowed, owner are copied), flushed to
 * disk, renamed over the target and the folder synced, so a failed or interrupted save leaves
 * any earlier file as it was and no temporary file behind. When no temporary file can be made
 * (no room for its name, a folder we may not write) the save fails before touching anything.
 * A target that is a device or a pipe has nothing to keep and is written in place (a pipe
 * with no reader fails at once rather than waiting). */
typedef struct fm__save {
    const char *path; /* as the caller gave it, for messages */
    FILE *file;
    int error;                      /* errno of the first failure */
    char target[FM_SAVE_PATH_SIZE]; /* path with its symbolic links followed */
    char temp[FM_SAVE_PATH_SIZE];   /* the temporary name, "" when written in place */
} fm__save;

/* Opens path for saving. FM_OK, or FM_ERR_IO with "path: cannot open for writing: why" and
 * nothing on disk changed. */
fm_result fm__save_begin(fm__save *s, const char *path, fm_error *err);

/* An fm_write_fn writing to the file; user is the fm__save. */
int32_t fm__save_write(void *user, const void *data, size_t size);

/* Closes the file and, when nothing failed (failed: the writer reported a failed write), puts
 * it in place; otherwise the temporary file is removed and the target is as it was. Call it
 * once for every successful fm__save_begin. FM_OK with err marked as success, or FM_ERR_IO
 * with "path: write failed: why" (or "path: cannot replace it: why"). Messages show a path
 * longer than 240 bytes as "..." and its end, so that the reason fits. */
fm_result fm__save_end(fm__save *s, int failed, fm_error *err);

#endif
