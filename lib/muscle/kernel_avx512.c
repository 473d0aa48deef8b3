/* The fast kernels (kernel_vector.c) for AVX-512 F, VL and DQ (x86-64): compiled with -mavx512f
 * -mavx512vl -mavx512dq -mavx2 -mfma, -ffp-contract=off keeping their results bit-identical to
 * the scalar reference. */
#define FM__KERNEL_SUFFIX avx512
#include "kernel_vector.c"
