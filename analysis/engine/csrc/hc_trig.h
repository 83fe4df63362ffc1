/* sin and cos for the per-step functions of the generated models (HC_SIN, HC_COS).
 *
 * The generated model source calls HC_SIN and HC_COS in its per-step functions (the
 * right-hand side, the Jacobian, the switching functions, the outputs) and falls back to
 * the C library's sin and cos when the including translation unit defines neither (the
 * generated model compiled on its own). The simulation core's extension and an exported
 * FMU include this header before the model: there
 * they are the inline functions below, which the compiler shares between the sin and the
 * cos of one argument and interleaves with the rest of the right-hand side. The C
 * library's sincos is an out-of-line call (23 % of perf's samples of the half-car's 400 s
 * run before these kernels; the benchmark's levers table times the run with each).
 *
 * Accuracy: under 1 ulp of the true value for |x| < HC_TRIG_LIMIT (tested against mpmath
 * in tests/engine/test_trig.py, on random arguments and on the doubles nearest to k pi/2,
 * where the reduction cancels most; that file also recomputes every constant here); the C
 * library's sin and cos beyond it and for non-finite x. sin(-0) = -0.
 *
 *  - Reduction: x = k pi/2 + r, |r| <= pi/4 (Cody and Waite): k = x 2/pi rounded to the
 *    nearest integer, r = (((x - k P1) - k P2) - k P3) - k P4 with P1 + P2 + P3 + P4 = pi/2
 *    to 152 bits. P1, P2 and P3 carry 33 significant bits each, so k P1, k P2 and k P3 are
 *    exact for |k| <= 2^20, which |x| < HC_TRIG_LIMIT guarantees; x - k P1 is exact
 *    (Sterbenz), and the rounding errors of the other subtractions go into a low part r_lo.
 *  - Kernels on |r| <= pi/4, z = r^2:  sin r = r + r z S(z),  cos r = 1 - z/2 + z^2 C(z),
 *    S and C the degree-5 Chebyshev interpolants (mpmath.chebyfit, 6 coefficients, 50
 *    digits) of (sin(sqrt z)/sqrt z - 1)/z and (cos(sqrt z) - 1 + z/2)/z^2 on [0, (pi/4)^2]:
 *    truncation errors 1.3e-17 relative (sin) and 4.9e-19 absolute (cos), evaluated by
 *    Estrin's scheme (a short dependency chain).
 *  - Quadrant k mod 4: sin x = (s, c, -s, -c), cos x = (c, -s, -c, s).
 * The translation unit is compiled with -ffp-contract=off and without -ffast-math (see
 * analysis/engine/build.py), so the reduction's exact steps stay exact and the results do
 * not depend on whether the CPU has FMA.
 */
#ifndef HC_TRIG_H
#define HC_TRIG_H

#include <math.h>
#include <stdint.h>

/* |x| below which the reduction above is used [rad]: 1e6 < 2^20 pi/2 */
#define HC_TRIG_LIMIT 1.0e6

static const double HC_TWO_OVER_PI = 0x1.45f306dc9c883p-1;
static const double HC_PIO2_1 = 0x1.921fb54400000p+0;  /* pi/2, its first 33 bits */
static const double HC_PIO2_2 = 0x1.0b4611a600000p-34; /* the next 33 */
static const double HC_PIO2_3 = 0x1.3198a2e000000p-69; /* the next 33 */
static const double HC_PIO2_4 = 0x1.b839a252049c1p-104; /* the next 53 */
/* pi/4 rounded down: |x| <= HC_PI_4 needs no reduction */
static const double HC_PI_4 = 0x1.921fb54442d18p-1;
/* 1.5 * 2^52: adding and subtracting it rounds |v| < 2^51 to the nearest integer */
static const double HC_ROUNDER = 0x1.8p52;

static const double HC_SIN_S[6] = {
    -0x1.5555555555555p-3, 0x1.1111111110bb2p-7, -0x1.a01a019e83aaep-13,
    0x1.71de37968a100p-19, -0x1.ae600b02b6262p-26, 0x1.5e0b19f8b1451p-33,
};
static const double HC_COS_C[6] = {
    0x1.5555555555555p-5, -0x1.6c16c16c16967p-10, 0x1.a01a019f4eb01p-16,
    -0x1.27e4fa17da09ep-22, 0x1.1eeb68e93b64cp-29, -0x1.907da367a37cbp-37,
};

/* c0 + c1 z + ... + c5 z^5 by Estrin's scheme */
static inline double hc_trig_poly(const double *c, double z, double z2)
{
    const double lo = c[0] + c[1] * z, mid = c[2] + c[3] * z, hi = c[4] + c[5] * z;
    return lo + z2 * (mid + z2 * hi);
}

/* x - k pi/2 = *r + *r_lo with |*r| <= pi/4 (about) and |*r_lo| <= ulp(*r), k mod 4 in *quadrant;
 * for |x| < HC_TRIG_LIMIT. a and the products b, c are exact; *r_lo collects the rounding errors
 * of the two subtractions after the first (each exact by Fast2Sum) and the tail k P4. */
static inline void hc_trig_reduce(double x, double *r, double *r_lo, unsigned *quadrant)
{
    const double k = (x * HC_TWO_OVER_PI + HC_ROUNDER) - HC_ROUNDER;
    *quadrant = (unsigned)(int64_t)k & 3u;
    const double a = x - k * HC_PIO2_1, b = k * HC_PIO2_2, c = k * HC_PIO2_3;
    const double ab = a - b, abc = ab - c;
    *r = abc;
    *r_lo = (((a - ab) - b) + ((ab - abc) - c)) - k * HC_PIO2_4;
}

/* sin(r + r_lo) for |r| <= pi/4, |r_lo| <= ulp(r) */
static inline double hc_sin_kernel(double r, double r_lo)
{
    const double z = r * r;
    return r + (r * z * hc_trig_poly(HC_SIN_S, z, z * z) + r_lo * (1.0 - 0.5 * z));
}

/* cos(r + r_lo) for |r| <= pi/4, |r_lo| <= ulp(r) */
static inline double hc_cos_kernel(double r, double r_lo)
{
    const double z = r * r, h = 0.5 * z, one_h = 1.0 - h;
    /* (1 - h) rounds; ((1 - one_h) - h) is its rounding error, exactly */
    return one_h + (((1.0 - one_h) - h) + (z * z * hc_trig_poly(HC_COS_C, z, z * z) - r * r_lo));
}

/* sin x and cos x for |x| < HC_TRIG_LIMIT. Both kernels are evaluated and then selected, without
 * branches on the quadrant, so that the sin and the cos of one argument (which the generated code
 * always asks for together) share every operation; |x| <= pi/4 (a pitch angle) skips the reduction. */
static inline void hc_sincos_reduced(double x, double *s, double *c)
{
    double r = x, r_lo = 0.0;
    unsigned q = 0u;
    if (!(fabs(x) <= HC_PI_4)) hc_trig_reduce(x, &r, &r_lo, &q);
    const double sk = hc_sin_kernel(r, r_lo), ck = hc_cos_kernel(r, r_lo);
    const double a = (q & 1u) ? ck : sk, b = (q & 1u) ? sk : ck;
    *s = (q & 2u) ? -a : a;
    *c = ((q + 1u) & 2u) ? -b : b;
}

static inline double hc_sin(double x)
{
    if (!(fabs(x) < HC_TRIG_LIMIT)) return sin(x);
    if (fabs(x) < 0x1p-27) return x; /* sin x = x to rounding; keeps the sign of -0 */
    double s, c;
    hc_sincos_reduced(x, &s, &c);
    return s;
}

static inline double hc_cos(double x)
{
    if (!(fabs(x) < HC_TRIG_LIMIT)) return cos(x);
    double s, c;
    hc_sincos_reduced(x, &s, &c);
    return c;
}

#define HC_SIN hc_sin
#define HC_COS hc_cos

#endif
