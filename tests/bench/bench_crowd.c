/* bench_crowd: the crowd case alone (tests/bench/crowd.c says what it times), as a table or
 * as JSON of bench_evaluate's shape. A program that prints figures, not a test. */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "facemuscle/facemuscle.h"

#include "bench_timer.h"
#include "crowd.h"

static void usage(FILE *f)
{
    fprintf(f,
            "usage: bench_crowd [--faces N] [--frames N] [--runs N] [--json] [--help]\n"
            "Times N speaking faces with normals over one shared default rig, at detail 1 and\n"
            "2, on 1 and 2 threads, and reports the bytes a face and a track take.\n"
            "  --faces N   faces in the crowd (default 256)\n"
            "  --frames N  frames per pass (default 60)\n"
            "  --runs N    timed passes (default 11)\n"
            "  --json      print the figures as one JSON object instead of a table\n");
}

static int parse_count(const char *flag, const char *text, uint32_t *out)
{
    char *end;
    errno = 0;
    unsigned long v = text ? strtoul(text, &end, 10) : 0;
    if (!text || errno || end == text || *end || text[0] == '-' || v < 1 || v > 1000000ul) {
        fprintf(stderr, "bench_crowd: %s expects a whole number from 1 to 1000000, got '%s'\n",
                flag, text ? text : "");
        return 0;
    }
    *out = (uint32_t)v;
    return 1;
}

int main(int argc, char **argv)
{
    crowd_options opt = {256, 60, 11};
    int json = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *value = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
            usage(stdout);
            return 0;
        } else if (strcmp(a, "--json") == 0) {
            json = 1;
        } else if (strcmp(a, "--faces") == 0 || strcmp(a, "--frames") == 0 ||
                   strcmp(a, "--runs") == 0) {
            uint32_t *slot = a[2] == 'r' ? &opt.runs : a[3] == 'a' ? &opt.faces : &opt.frames;
            if (!parse_count(a, value, slot))
                return 2;
            i++;
        } else {
            fprintf(stderr, "bench_crowd: unknown argument '%s'\n", a);
            usage(stderr);
            return 2;
        }
    }

    crowd_report report;
    if (crowd_run(&opt, &report) != 0)
        return 1;
    if (json) {
        printf("{\"library\":\"%s\",\"clock\":\"CLOCK_MONOTONIC\",\"runs\":%u,\"frames\":%u,"
               "\"timer_overhead_ns\":%.17g,\"cases\":[",
               fm_version_string(), (unsigned)opt.runs, (unsigned)opt.frames,
               timer_overhead_ns());
        crowd_print_json_case(&opt, &report);
        printf("],\"control_sum\":%.17g}\n", report.control);
        return 0;
    }
    printf("libfacemuscle %s: ", fm_version_string());
    crowd_print_table(&opt, &report);
    printf("  control sum: %.6g\n", report.control);
    return 0;
}
