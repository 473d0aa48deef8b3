/* The fast kernels (kernel_vector.c) for AVX2 with FMA (x86-64): compiled with -mavx2 -mfma,
 * -ffp-contract=off keeping their results bit-identical to the scalar reference. */
#define FM__KERNEL_SUFFIX avx2
#include "kernel_vector.c"
