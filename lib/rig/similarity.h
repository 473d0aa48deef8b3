/* The similarity (rotation, uniform scale, translation) that best maps one weighted point set
 * onto another in the least-squares sense: Horn's closed form with quaternions (1987), with
 * the scale of Umeyama (1991). Used by the solver to find the pose of targets given in a frame
 * of their own. */
#ifndef FM_SIMILARITY_H
#define FM_SIMILARITY_H

#include <stdint.h>

typedef struct fm__similarity {
    double scale;
    double rotation[9]; /* row-major, proper */
    double translation[3];
} fm__similarity;

/* The similarity minimising sum_i w_i |scale R p_i + translation - q_i|^2 over n points
 * (p and q: 3 doubles each, interleaved). Points of weight 0 are ignored. When the p_i
 * coincide, the rotation is the identity and the scale 1; when the weights are all 0, the
 * identity. Never allocates. */
void fm__similarity_fit(const double *p, const double *q, const float *w, uint32_t n,
                        fm__similarity *out);

/* p = R' (q - translation) / scale: the inverse of q = scale R p + translation. */
void fm__similarity_invert(const fm__similarity *s, const double q[3], double p[3]);

#endif
