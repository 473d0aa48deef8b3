/* The fast kernels (kernel_vector.c) for AArch64, where NEON is always present,
 * -ffp-contract=off keeping their results bit-identical to the scalar reference. */
#define FM__KERNEL_SUFFIX neon
#include "kernel_vector.c"
