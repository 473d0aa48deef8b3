/* The crowd case, shared by bench_crowd and bench_evaluate: N speaking faces with normals over
 * one default rig, timed on 1 and 2 threads at detail 1 and 2 (see crowd.c). */
#ifndef FM_BENCH_CROWD_H
#define FM_BENCH_CROWD_H

#include <stddef.h>
#include <stdint.h>

#define CROWD_MAX_ROWS 12

typedef struct crowd_options {
    uint32_t faces, frames, runs;
} crowd_options;

typedef struct crowd_row {
    uint32_t detail, threads, faces, vertices;
    const char *normals; /* "combined", "separate" or "incremental" */
    double face_ns_median, face_ns_min;
    double faces_per_core_60hz, faces_60hz;
    size_t bytes_per_face, allocations_per_face;
} crowd_row;

typedef struct crowd_report {
    crowd_row rows[CROWD_MAX_ROWS];
    uint32_t row_count;
    double normals_diff[2];      /* per detail: the other ways against "combined" */
    double write_ns_per_face[2]; /* per detail: memset of every face's buffer, per face */
    size_t bytes_per_track, allocations_per_track;
    double control; /* a sum of outputs, so that no frame is optimised away */
} crowd_report;

/* Measures every row. Returns 0, or 1 after printing an error. */
int crowd_run(const crowd_options *opt, crowd_report *out);

/* The case as one JSON object of bench_evaluate's "cases" shape (name "crowd"). */
void crowd_print_json_case(const crowd_options *opt, const crowd_report *r);

/* The case as a table. */
void crowd_print_table(const crowd_options *opt, const crowd_report *r);

#endif
