/* Benchmark yardstick only: the half-car right-hand side written by hand (cm reading of eq. (1),
 * Table 1 exponents), as tight as we know how, to measure how close the generated code comes.
 * Not used by any study. Parameters arrive as the flat array p in the documented order
 * (m_b J m_f m_r l_f l_r k_f2 k_r2 k_f1 k_r1 n_f2 n_r2 n_f1 n_r1 c_f2u c_f2d c_r2u c_r2d c_f1 c_r1 A f alpha g).
 * Its per-step sin and cos are the generated code's (HC_SIN, HC_COS: the core's inline kernels
 * in the benchmark's translation unit), so the two differ only in how the rest is written. */
#include <math.h>

typedef struct {
    double inv_mb, inv_J, inv_mf, inv_mr, lf, lr;
    double kf2, kr2, kf1, kr1;        /* in cm-reading units: k/100 */
    double dsf2, dsr2, dsf1, dsr1;    /* static deflections [m] */
    double cf2u, cf2d, cr2u, cr2d, cf1, cr1;
    double A, w, cos_a, sin_a, g;
} hand_consts;

void hand_prepare(const double *p, hand_consts *c)
{
    const double mb = p[0], J = p[1], mf = p[2], mr = p[3], lf = p[4], lr = p[5], g = p[23];
    const double front = mb * g * lr / (lf + lr), rear = mb * g * lf / (lf + lr);
    c->inv_mb = 1.0 / mb; c->inv_J = 1.0 / J; c->inv_mf = 1.0 / mf; c->inv_mr = 1.0 / mr;
    c->lf = lf; c->lr = lr;
    c->kf2 = p[6] / 100.0; c->kr2 = p[7] / 100.0; c->kf1 = p[8] / 100.0; c->kr1 = p[9] / 100.0;
    /* (k/100) |100 D|^n = load  ->  D = (load / (k/100))^(1/n) / 100 */
    c->dsf2 = pow(front / c->kf2, 1.0 / 1.5) / 100.0;
    c->dsr2 = pow(rear / c->kr2, 1.0 / 1.5) / 100.0;
    c->dsf1 = pow((front + mf * g) / c->kf1, 1.0 / 1.25) / 100.0;
    c->dsr1 = pow((rear + mr * g) / c->kr1, 1.0 / 1.25) / 100.0;
    c->cf2u = p[14]; c->cf2d = p[15]; c->cr2u = p[16]; c->cr2d = p[17]; c->cf1 = p[18]; c->cr1 = p[19];
    c->A = p[20]; c->w = 2.0 * 3.14159265358979323846 * p[21]; c->cos_a = cos(p[22]); c->sin_a = sin(p[22]);
    c->g = g;
}

void hand_rhs(double t, const double *y, const hand_consts *c, double *dy)
{
    const double s = HC_SIN(y[1]), co = HC_COS(y[1]);
    const double sw = HC_SIN(c->w * t), cw = HC_COS(c->w * t);
    const double road_f = c->A * sw, road_r = c->A * (sw * c->cos_a + cw * c->sin_a);
    const double vroad_f = c->A * c->w * cw, vroad_r = c->A * c->w * (cw * c->cos_a - sw * c->sin_a);
    /* deformations in cm */
    const double df2 = 100.0 * (y[0] - c->dsf2 - y[2] - c->lf * s);
    const double dr2 = 100.0 * (y[0] - c->dsr2 - y[3] + c->lr * s);
    const double df1 = 100.0 * (y[2] - c->dsf1 - road_f);
    const double dr1 = 100.0 * (y[3] - c->dsr1 - road_r);
    const double fs_f2 = c->kf2 * df2 * sqrt(fabs(df2));
    const double fs_r2 = c->kr2 * dr2 * sqrt(fabs(dr2));
    const double fs_f1 = c->kf1 * df1 * sqrt(sqrt(fabs(df1)));
    const double fs_r1 = c->kr1 * dr1 * sqrt(sqrt(fabs(dr1)));
    const double vf2 = y[4] - y[6] - c->lf * y[5] * co;
    const double vr2 = y[4] - y[7] + c->lr * y[5] * co;
    const double Ff = fs_f2 + (vf2 >= 0.0 ? c->cf2u : c->cf2d) * vf2;
    const double Fr = fs_r2 + (vr2 >= 0.0 ? c->cr2u : c->cr2d) * vr2;
    dy[0] = y[4];
    dy[1] = y[5];
    dy[2] = y[6];
    dy[3] = y[7];
    dy[4] = (-Ff - Fr) * c->inv_mb - c->g;
    dy[5] = (Ff * c->lf - Fr * c->lr) * co * c->inv_J;
    dy[6] = (Ff - fs_f1 - c->cf1 * (y[6] - vroad_f)) * c->inv_mf - c->g;
    dy[7] = (Fr - fs_r1 - c->cr1 * (y[7] - vroad_r)) * c->inv_mr - c->g;
}

/* The same tight loop for both right-hand sides: the output feeds the next input so that
 * nothing is optimised away and each call waits for the previous one, as in a RK stage. */
double bench_generated(long n, const double *w)
{
    double y[8] = {0.01, 0.02, -0.01, 0.02, 0.1, -0.2, 0.3, 0.1}, dy[8], acc = 0.0;
    unsigned mismatch = 0u;
    for (long i = 0; i < n; ++i) {
        model_rhs(1e-3 * (double)i, y, w, HC_PHYSICAL, &mismatch, dy);
        for (int j = 0; j < 8; ++j) {
            y[j] += 1e-9 * dy[j];
            acc += dy[j];
        }
    }
    return acc;
}

double bench_handwritten(long n, const double *p)
{
    hand_consts c;
    hand_prepare(p, &c);
    double y[8] = {0.01, 0.02, -0.01, 0.02, 0.1, -0.2, 0.3, 0.1}, dy[8], acc = 0.0;
    for (long i = 0; i < n; ++i) {
        hand_rhs(1e-3 * (double)i, y, &c, dy);
        for (int j = 0; j < 8; ++j) {
            y[j] += 1e-9 * dy[j];
            acc += dy[j];
        }
    }
    return acc;
}

/* Agreement check: the two right-hand sides at one state. */
void compare_rhs(double t, const double *y, const double *w, const double *p, double *generated, double *hand)
{
    hand_consts c;
    unsigned mismatch = 0u;
    hand_prepare(p, &c);
    model_rhs(t, y, w, HC_PHYSICAL, &mismatch, generated);
    hand_rhs(t, y, &c, hand);
}
