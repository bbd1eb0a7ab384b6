/* Particle backend: the elastic pair collision of the seed report (momentum and kinetic energy
   of the pair conserved) and the positional separation that keeps particles from overlapping. */
#ifndef LAVA_PT_COLLIDE_H
#define LAVA_PT_COLLIDE_H

#include <math.h>

/* Elastic impulse along the unit normal n (from particle 1 towards particle 2), applied only
   when the pair approaches (v1.n > v2.n): P = 2 (v1.n - v2.n) / (m1 + m2),
   v1 -= P m2 n, v2 += P m1 n. Returns 1 if it bounced, 0 if the pair was separating. */
static inline int lava_pt_collide_impulse(double m1, double m2, const double n[3],
                                        double v1[3], double v2[3])
{
    double approach = (v1[0] - v2[0]) * n[0] + (v1[1] - v2[1]) * n[1] + (v1[2] - v2[2]) * n[2];
    if (!(approach > 0.0) || !(m1 + m2 > 0.0))
        return 0;
    double p = 2.0 * approach / (m1 + m2);
    for (int k = 0; k < 3; k++) {
        v1[k] -= p * m2 * n[k];
        v2[k] += p * m1 * n[k];
    }
    return 1;
}

/* Unit direction for a pair at the same point, from their indices: deterministic, different
   for different pairs, never zero. */
static inline void lava_pt_collide_fallback_normal(unsigned i, unsigned j, double n[3])
{
    unsigned h = i * 2654435761u ^ j * 40503u;
    double a = (double)(h % 6283u) * 1e-3, b = (double)((h / 6283u) % 3141u) * 1e-3;
    n[0] = sin(b) * cos(a);
    n[1] = cos(b);
    n[2] = sin(b) * sin(a);
}

/* Moves two particles apart along their centre line so they are at least `contact` apart,
   each by its inverse-mass share (momentum of positions: the mass centre does not move).
   p1, p2 are positions; i, j name the pair for the coincident case. Returns the overlap. */
static inline double lava_pt_collide_separate(double m1, double m2, double contact,
                                            double p1[3], double p2[3], unsigned i, unsigned j)
{
    double d[3] = {p2[0] - p1[0], p2[1] - p1[1], p2[2] - p1[2]};
    double r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    if (!(r2 < contact * contact) || !(m1 + m2 > 0.0))
        return 0.0;
    double r = sqrt(r2), n[3];
    if (r > 1e-9 * contact) {
        for (int k = 0; k < 3; k++)
            n[k] = d[k] / r;
    } else {
        lava_pt_collide_fallback_normal(i, j, n);
    }
    double overlap = contact - r;
    double s1 = overlap * m2 / (m1 + m2), s2 = overlap * m1 / (m1 + m2);
    for (int k = 0; k < 3; k++) {
        p1[k] -= s1 * n[k];
        p2[k] += s2 * n[k];
    }
    return overlap;
}

#endif
