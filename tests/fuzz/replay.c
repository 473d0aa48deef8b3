/* Replays fuzz inputs without libFuzzer, so every target also builds and runs in a normal
 * build: each file named on the command line, and each file in each folder named, goes once
 * through the target's LLVMFuzzerTestOneInput, folders in name order. Every allocation failure
 * point of every input is tried (FM_FUZZ_EVERY_FAILURE, fuzz_alloc.h) unless the environment
 * already sets it. Fails when it finds no input, so a missing corpus cannot pass. A failing
 * input aborts, as under libFuzzer; the driver names each file before running it. */
#include <dirent.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int replay_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return -1;
    }
    size_t cap = 4096, size = 0;
    uint8_t *data = malloc(cap);
    size_t n;
    while (data && (n = fread(data + size, 1, cap - size, f)) > 0) {
        size += n;
        if (size == cap) {
            uint8_t *grown = realloc(data, cap * 2);
            if (!grown) {
                free(data);
                data = NULL;
                break;
            }
            data = grown;
            cap *= 2;
        }
    }
    int bad = ferror(f) || !data;
    fclose(f);
    if (bad) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        free(data);
        return -1;
    }
    fprintf(stderr, "replay: %s (%zu bytes)\n", path, size);
    /* A copy of exactly the input's size, so a read past its end is caught under ASan. */
    uint8_t *exact = malloc(size ? size : 1);
    if (!exact) {
        free(data);
        return -1;
    }
    memcpy(exact, data, size);
    free(data);
    LLVMFuzzerTestOneInput(exact, size);
    free(exact);
    return 0;
}

static int by_name(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* The folder's regular files, in name order. Returns how many, or -1. */
static long replay_folder(const char *folder)
{
    DIR *d = opendir(folder);
    if (!d) {
        fprintf(stderr, "replay: cannot open the folder %s\n", folder);
        return -1;
    }
    char **names = NULL;
    size_t count = 0, cap = 0;
    struct dirent *e;
    long result = 0;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        if (count == cap) {
            cap = cap ? cap * 2 : 64;
            char **grown = realloc(names, cap * sizeof *names);
            if (!grown) {
                result = -1;
                break;
            }
            names = grown;
        }
        size_t n = strlen(folder) + strlen(e->d_name) + 2;
        if (!(names[count] = malloc(n))) {
            result = -1;
            break;
        }
        snprintf(names[count++], n, "%s/%s", folder, e->d_name);
    }
    closedir(d);
    if (result == 0 && count > 1)
        qsort(names, count, sizeof *names, by_name);
    for (size_t k = 0; k < count; k++) {
        struct stat st;
        if (result >= 0 && stat(names[k], &st) == 0 && S_ISREG(st.st_mode))
            result = replay_file(names[k]) == 0 ? result + 1 : -1;
        free(names[k]);
    }
    free(names);
    return result;
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: %s corpus-folder-or-file...\n", argv[0]);
        return 2;
    }
    setenv("FM_FUZZ_EVERY_FAILURE", "1", 0);
    long total = 0;
    for (int i = 1; i < argc; i++) {
        struct stat st;
        if (stat(argv[i], &st) != 0) {
            fprintf(stderr, "replay: no such file or folder: %s\n", argv[i]);
            return 1;
        }
        long n = S_ISDIR(st.st_mode) ? replay_folder(argv[i]) : replay_file(argv[i]) == 0 ? 1 : -1;
        if (n < 0)
            return 1;
        total += n;
    }
    if (total == 0) {
        fprintf(stderr, "replay: no inputs\n");
        return 1;
    }
    printf("replayed %ld inputs\n", total);
    return 0;
}
