/* Horn's absolute orientation with quaternions, and Umeyama's scale (similarity.h). */
#include <math.h>
#include <string.h>

#include "similarity.h"

/* The eigenvector of the largest eigenvalue of the symmetric 4 x 4 matrix a (destroyed), by
 * cyclic Jacobi rotations: small, exact to rounding, and without the sign trouble of a 3 x 3
 * SVD (a quaternion always gives a proper rotation). */
static void largest_eigenvector(double a[4][4], double out[4])
{
    double v[4][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}, {0, 0, 0, 1}};
    for (int sweep = 0; sweep < 64; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int p = 0; p < 4; p++) {
            diag += a[p][p] * a[p][p];
            for (int q = p + 1; q < 4; q++)
                off += a[p][q] * a[p][q];
        }
        if (off <= 1e-30 * diag || off == 0.0)
            break;
        for (int p = 0; p < 4; p++)
            for (int q = p + 1; q < 4; q++) {
                if (a[p][q] == 0.0)
                    continue;
                double theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                double t = (theta >= 0.0 ? 1.0 : -1.0) /
                           (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < 4; k++) { /* a = J' a J, columns then rows */
                    double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 4; k++) {
                    double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 4; k++) {
                    double vkp = v[k][p], vkq = v[k][q];
                    v[k][p] = c * vkp - s * vkq;
                    v[k][q] = s * vkp + c * vkq;
                }
            }
    }
    int best = 0;
    for (int p = 1; p < 4; p++)
        if (a[p][p] > a[best][best])
            best = p;
    for (int k = 0; k < 4; k++)
        out[k] = v[k][best];
}

static void identity(fm__similarity *out)
{
    memset(out, 0, sizeof *out);
    out->scale = 1.0;
    out->rotation[0] = out->rotation[4] = out->rotation[8] = 1.0;
}

void fm__similarity_fit(const double *p, const double *q, const float *w, uint32_t n,
                        fm__similarity *out)
{
    identity(out);
    double total = 0.0, cp[3] = {0, 0, 0}, cq[3] = {0, 0, 0};
    for (uint32_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0;
        total += wi;
        for (int k = 0; k < 3; k++) {
            cp[k] += wi * p[3 * i + k];
            cq[k] += wi * q[3 * i + k];
        }
    }
    if (!(total > 0.0))
        return;
    for (int k = 0; k < 3; k++) {
        cp[k] /= total;
        cq[k] /= total;
    }
    /* s[a][b] = sum w (p - cp)_a (q - cq)_b, and the spread of p for the scale. */
    double s[3][3] = {{0}}, spread = 0.0;
    for (uint32_t i = 0; i < n; i++) {
        double wi = w ? w[i] : 1.0, dp[3], dq[3];
        for (int k = 0; k < 3; k++) {
            dp[k] = p[3 * i + k] - cp[k];
            dq[k] = q[3 * i + k] - cq[k];
        }
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                s[a][b] += wi * dp[a] * dq[b];
        spread += wi * (dp[0] * dp[0] + dp[1] * dp[1] + dp[2] * dp[2]);
    }
    if (spread > 0.0) {
        double m[4][4] = {
            {s[0][0] + s[1][1] + s[2][2], s[1][2] - s[2][1], s[2][0] - s[0][2],
             s[0][1] - s[1][0]},
            {s[1][2] - s[2][1], s[0][0] - s[1][1] - s[2][2], s[0][1] + s[1][0],
             s[2][0] + s[0][2]},
            {s[2][0] - s[0][2], s[0][1] + s[1][0], -s[0][0] + s[1][1] - s[2][2],
             s[1][2] + s[2][1]},
            {s[0][1] - s[1][0], s[2][0] + s[0][2], s[1][2] + s[2][1],
             -s[0][0] - s[1][1] + s[2][2]}};
        double e[4];
        largest_eigenvector(m, e);
        double len = sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2] + e[3] * e[3]);
        double qw = e[0] / len, x = e[1] / len, y = e[2] / len, z = e[3] / len;
        double *r = out->rotation;
        r[0] = 1 - 2 * (y * y + z * z), r[1] = 2 * (x * y - qw * z), r[2] = 2 * (x * z + qw * y);
        r[3] = 2 * (x * y + qw * z), r[4] = 1 - 2 * (x * x + z * z), r[5] = 2 * (y * z - qw * x);
        r[6] = 2 * (x * z - qw * y), r[7] = 2 * (y * z + qw * x), r[8] = 1 - 2 * (x * x + y * y);
        /* Umeyama's scale: the trace of R's action on the cross-covariance over the spread. */
        double along = 0.0;
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++)
                along += r[3 * b + a] * s[a][b];
        out->scale = along > 0.0 ? along / spread : 1.0;
    }
    double rc[3];
    for (int k = 0; k < 3; k++)
        rc[k] = out->rotation[3 * k] * cp[0] + out->rotation[3 * k + 1] * cp[1] +
                out->rotation[3 * k + 2] * cp[2];
    for (int k = 0; k < 3; k++)
        out->translation[k] = cq[k] - out->scale * rc[k];
}

void fm__similarity_invert(const fm__similarity *s, const double q[3], double p[3])
{
    double d[3] = {q[0] - s->translation[0], q[1] - s->translation[1],
                   q[2] - s->translation[2]};
    for (int k = 0; k < 3; k++)
        p[k] = (s->rotation[k] * d[0] + s->rotation[3 + k] * d[1] + s->rotation[6 + k] * d[2]) /
               s->scale;
}
