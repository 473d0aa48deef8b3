/* Shared helpers for the cmocka suites. Include after <cmocka.h>'s prerequisites. */
#ifndef FM_TEST_H
#define FM_TEST_H

#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "facemuscle/facemuscle.h"

/* 1 when ../shared/facedata is present (its README is found). */
int fm_test_have_facedata(void);

/* dir/name under FM_FACEDATA_DIR, in a static buffer per call site slot (0..3). */
const char *fm_test_facedata(int slot, const char *relative);

/* Skips the current test with a message saying which data is missing. */
#define FM_REQUIRE_FACEDATA()                                                                      \
    do {                                                                                           \
        if (!fm_test_have_facedata()) {                                                            \
            print_message("skipped: reference data not found at %s\n", FM_FACEDATA_DIR);           \
            skip();                                                                                \
        }                                                                                          \
    } while (0)

/* An allocator that fails the n-th allocation (counting from 1; 0 never fails) and counts
 * live blocks and bytes, for leak and failure-injection tests. */
typedef struct fm_test_alloc {
    fm_allocator hooks;
    long fail_at;
    long calls;
    long live_blocks;
    long long live_bytes;
} fm_test_alloc;

void fm_test_alloc_init(fm_test_alloc *t, long fail_at);

/* A small triangle fan grid mesh in the z = 0 plane: (n+1) x (n+1) vertices spaced `step`
 * apart, centred on the origin, 2 n n triangles. */
fm_mesh *fm_test_grid(uint32_t n, float step);

/* The bits of a float, and the float of given bits. */
uint32_t fm_test_bits(float f);
float fm_test_float(uint32_t bits);

/* A mesh of n loose points (no polygons): the formulas act on vertices, not on faces.
 * Fails the test if the mesh cannot be made. */
fm_mesh *fm_test_points(const float *xyz, uint32_t n);

/* A muscle layer over mesh in the given mode; fails the test (printing the message) if the
 * layer cannot be built. */
fm_muscles *fm_test_layer(const fm_mesh *mesh, const fm_muscle_desc *muscles, uint32_t n,
                          int32_t mode);

#endif
