/* The solver's inner problem: a convex quadratic with an L1 term over a box,
 *
 *     minimise  1/2 x'Hx - c'x + lambda sum_j |x_j|   over  lo <= x <= hi,
 *
 * H symmetric positive definite (the caller adds a small ridge), solved exactly by a primal
 * active-set method: each coordinate is either fixed (at lo, 0 or hi) or free with a sign, the
 * free ones solve their linear system (Cholesky), a step that leaves its region stops at the
 * first boundary it meets, and a fixed coordinate whose directional derivative is negative is
 * freed. Finite, and exact up to rounding, where coordinate descent would crawl along the
 * near-duplicate columns a face has (AU12 moves what AU12L and AU12R move together). */
#ifndef FM_BOX_QP_H
#define FM_BOX_QP_H

#include <stdint.h>

typedef struct fm__box_qp {
    uint32_t n;
    const double *h; /* n x n, row-major */
    const double *c; /* n */
    const double *lo, *hi;
    double lambda;
    /* Scratch the caller provides: fm__box_qp_work_size(n) doubles, n indices, n states. */
    double *work;
    uint32_t *index;
    uint8_t *state;
} fm__box_qp;

/* Doubles of work fm__box_qp_solve needs for n unknowns. */
static inline uint64_t fm__box_qp_work_size(uint32_t n)
{
    return (uint64_t)n * n + 3u * (uint64_t)n;
}

/* Solves from the feasible start x (n values, each within [lo, hi]; replaced by the
 * minimiser). Returns the active-set steps taken. Never allocates. */
uint32_t fm__box_qp_solve(const fm__box_qp *qp, double *x);

#endif
