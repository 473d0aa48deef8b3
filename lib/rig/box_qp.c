/* The box- and L1-constrained quadratic of box_qp.h, by a primal active set. */
#include <math.h>
#include <stddef.h>

#include "box_qp.h"

enum { FIXED = 0, FREE_POSITIVE = 1, FREE_NEGATIVE = 2 };

/* The interval a free coordinate may take: its sign's side of 0, within the box. */
static void region(const fm__box_qp *qp, uint32_t j, uint8_t state, double *a, double *b)
{
    *a = qp->lo[j];
    *b = qp->hi[j];
    if (state == FREE_POSITIVE && *a < 0.0)
        *a = 0.0;
    if (state == FREE_NEGATIVE && *b > 0.0)
        *b = 0.0;
}

/* In-place Cholesky of the k x k matrix a (row-major, lower triangle used) and the solve of
 * a z = b. A pivot the ridge should have kept positive but rounding did not is floored, so
 * that a singular system still gives a finite answer. */
static void cholesky_solve(double *a, uint32_t k, const double *b, double *z, double floor)
{
    for (uint32_t i = 0; i < k; i++) {
        for (uint32_t j = 0; j <= i; j++) {
            double s = a[i * k + j];
            for (uint32_t p = 0; p < j; p++)
                s -= a[i * k + p] * a[j * k + p];
            if (i == j)
                a[i * k + i] = sqrt(s > floor ? s : floor);
            else
                a[i * k + j] = s / a[j * k + j];
        }
    }
    for (uint32_t i = 0; i < k; i++) {
        double s = b[i];
        for (uint32_t p = 0; p < i; p++)
            s -= a[i * k + p] * z[p];
        z[i] = s / a[i * k + i];
    }
    for (uint32_t i = k; i-- > 0;) {
        double s = z[i];
        for (uint32_t p = i + 1; p < k; p++)
            s -= a[p * k + i] * z[p];
        z[i] = s / a[i * k + i];
    }
}

/* Solves the free coordinates' system with the fixed ones held, then moves toward its answer
 * as far as every free coordinate's region allows. Returns 1 when a coordinate met the edge
 * of its region (it is then fixed there), 0 when the whole step was taken. */
static int free_step(const fm__box_qp *qp, double *x, uint32_t k, double floor)
{
    uint32_t n = qp->n;
    double *a = qp->work, *b = a + (size_t)n * n, *z = b + n;
    const uint32_t *f = qp->index;
    for (uint32_t r = 0; r < k; r++) {
        uint32_t i = f[r];
        const double *hi = qp->h + (size_t)i * n;
        double sigma = qp->state[i] == FREE_POSITIVE ? 1.0 : -1.0;
        double s = qp->c[i] - qp->lambda * sigma;
        for (uint32_t j = 0; j < n; j++)
            if (qp->state[j] == FIXED)
                s -= hi[j] * x[j];
        b[r] = s;
        for (uint32_t q = 0; q <= r; q++)
            a[r * k + q] = hi[f[q]];
    }
    cholesky_solve(a, k, b, z, floor);

    double alpha = 1.0, edge = 0.0;
    uint32_t blocking = UINT32_MAX;
    for (uint32_t r = 0; r < k; r++) {
        uint32_t i = f[r];
        double lo, hi;
        region(qp, i, qp->state[i], &lo, &hi);
        double bound = z[r] < lo ? lo : z[r] > hi ? hi : z[r];
        if (bound == z[r])
            continue;
        double d = z[r] - x[i];
        double t = d != 0.0 ? (bound - x[i]) / d : 0.0;
        if (t < 0.0)
            t = 0.0;
        if (t < alpha) {
            alpha = t;
            blocking = i;
            edge = bound;
        }
    }
    for (uint32_t r = 0; r < k; r++) {
        uint32_t i = f[r];
        double lo, hi;
        region(qp, i, qp->state[i], &lo, &hi);
        double v = x[i] + alpha * (z[r] - x[i]);
        x[i] = v < lo ? lo : v > hi ? hi : v;
    }
    if (blocking == UINT32_MAX)
        return 0;
    x[blocking] = edge;
    qp->state[blocking] = FIXED;
    return 1;
}

/* The fixed coordinate whose move into a region lowers the objective fastest, with the sign
 * of that region, or UINT32_MAX when none does (the point is optimal). */
static uint32_t steepest_release(const fm__box_qp *qp, const double *x, double eps,
                                 uint8_t *out_state)
{
    uint32_t n = qp->n, best = UINT32_MAX;
    double best_slope = -eps;
    for (uint32_t j = 0; j < n; j++) {
        if (qp->state[j] != FIXED)
            continue;
        const double *hj = qp->h + (size_t)j * n;
        double g = -qp->c[j];
        for (uint32_t i = 0; i < n; i++)
            g += hj[i] * x[i];
        double v = x[j], l = qp->lambda;
        if (v < qp->hi[j]) { /* moving up: |x| grows when v >= 0 */
            double slope = g + (v >= 0.0 ? l : -l);
            if (slope < best_slope) {
                best_slope = slope;
                best = j;
                *out_state = v >= 0.0 ? FREE_POSITIVE : FREE_NEGATIVE;
            }
        }
        if (v > qp->lo[j]) { /* moving down: |x| grows when v <= 0 */
            double slope = -g + (v <= 0.0 ? l : -l);
            if (slope < best_slope) {
                best_slope = slope;
                best = j;
                *out_state = v > 0.0 ? FREE_POSITIVE : FREE_NEGATIVE;
            }
        }
    }
    return best;
}

uint32_t fm__box_qp_solve(const fm__box_qp *qp, double *x)
{
    uint32_t n = qp->n;
    double largest = 0.0;
    for (uint32_t j = 0; j < n; j++) {
        double v = x[j];
        qp->state[j] = v == qp->lo[j] || v == qp->hi[j] || v == 0.0 ? FIXED
                       : v > 0.0                                    ? FREE_POSITIVE
                                                                    : FREE_NEGATIVE;
        double d = qp->h[(size_t)j * n + j];
        if (d > largest)
            largest = d;
    }
    /* Slopes and pivots are compared with the matrix's own size, so that the test does not
     * depend on the unit of the mesh. */
    double eps = 1e-11 * (largest > 0.0 ? largest : 1.0);
    double floor = 1e-14 * (largest > 0.0 ? largest : 1.0);

    /* Each release is followed by steps that fix at most the coordinates freed so far; the
     * cap only guards against cycling on degenerate ties, which then end at a feasible point
     * no worse than the start. */
    uint32_t limit = 4 * n + 20, steps = 0;
    while (steps < limit) {
        uint32_t k = 0;
        for (uint32_t j = 0; j < n; j++)
            if (qp->state[j] != FIXED)
                qp->index[k++] = j;
        steps++;
        if (k > 0 && free_step(qp, x, k, floor))
            continue;
        uint8_t state = FIXED;
        uint32_t j = steepest_release(qp, x, eps, &state);
        if (j == UINT32_MAX)
            break;
        qp->state[j] = state;
    }
    return steps;
}
