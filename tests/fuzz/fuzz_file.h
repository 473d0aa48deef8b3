/* Files for the loaders that take only a path (the geoface files, landmarks files): the bytes
 * go into an in-memory file (memfd_create, Linux) opened by its /proc/self/fd path, so fuzzing
 * never touches the disk and parallel jobs share nothing. Elsewhere, or where memfd_create is
 * refused, into a temporary file named by the process id. Include this first: it needs
 * _GNU_SOURCE before any system header. */
#ifndef FUZZ_FILE_H
#define FUZZ_FILE_H

#if defined(__linux__) && !defined(_GNU_SOURCE)
#define _GNU_SOURCE
#endif

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <unistd.h>
#if defined(__linux__)
#include <sys/mman.h>
#endif

#define FUZZ_FILE_SLOTS 2

/* Writes the bytes into file `slot` (0 or 1) and returns its path, valid until the next call
 * for that slot. Aborts when the file cannot be written: that is the harness, not the input. */
static inline const char *fuzz_file(int slot, const uint8_t *data, size_t size)
{
    static int fds[FUZZ_FILE_SLOTS] = {-2, -2};
    static char paths[FUZZ_FILE_SLOTS][64];
    if (slot < 0 || slot >= FUZZ_FILE_SLOTS)
        abort();
#if defined(__linux__) && defined(MFD_CLOEXEC)
    if (fds[slot] == -2) {
        fds[slot] = memfd_create("fm-fuzz", MFD_CLOEXEC);
        if (fds[slot] >= 0)
            snprintf(paths[slot], sizeof paths[slot], "/proc/self/fd/%d", fds[slot]);
    }
    if (fds[slot] >= 0) {
        if (ftruncate(fds[slot], 0) != 0)
            abort();
        size_t done = 0;
        while (done < size) {
            ssize_t n = pwrite(fds[slot], data + done, size - done, (off_t)done);
            if (n <= 0)
                abort();
            done += (size_t)n;
        }
        return paths[slot];
    }
#endif
    fds[slot] = -1;
    snprintf(paths[slot], sizeof paths[slot], "/tmp/fm-fuzz-%ld-%d.dat", (long)getpid(), slot);
    FILE *f = fopen(paths[slot], "wb");
    if (!f || fwrite(data, 1, size, f) != size || fclose(f) != 0)
        abort();
    return paths[slot];
}

#endif
