/* Butcher tableau of Tsit5 (Tsitouras 5(4), seven stages, first same as last) and its
 * free 4th-order dense output.
 *
 * Published constants: Ch. Tsitouras, Runge-Kutta pairs of order 5(4) satisfying only the
 * first column simplifying assumption, Comput. Math. Appl. 62 (2011) 770-775 (the pair and
 * the interpolant given there, expanded in powers of theta). Written out as IEEE doubles;
 * tests/engine/test_integrate.py checks them against the order conditions: the 17 of order 5
 * for TS_B, the 8 of order 4 for the embedded weights TS_B - TS_E, and the 8 of order 4 for
 * the interpolant at any theta.
 *
 * Stages 0..5 advance the solution; stage 6 is f(t + h, y_new) (first-same-as-last), so
 * TS_A[6] = TS_B. Dense output: y(t + theta h) = y + h sum_j b_j(theta) K_j with
 * b_j(theta) = sum_p TS_R[j][p] theta^(p+1). */
#ifndef HC_TSIT5_TABLEAU_H
#define HC_TSIT5_TABLEAU_H

static const double TS_C[7] = {0.0, 0.161, 0.327, 0.9, 0.9800255409045097, 1.0, 1.0};

static const double TS_A[7][7] = {
    {0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {0.161, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0},
    {-0.008480655492356989, 0.335480655492357, 0.0, 0.0, 0.0, 0.0, 0.0},
    {2.8971530571054935, -6.359448489975075, 4.3622954328695815, 0.0, 0.0, 0.0, 0.0},
    {5.325864828439257, -11.748883564062828, 7.4955393428898365, -0.09249506636175525, 0.0, 0.0, 0.0},
    {5.86145544294642, -12.92096931784711, 8.159367898576159, -0.071584973281401, -0.028269050394068383, 0.0, 0.0},
    {0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742, -3.290069515436081, 2.324710524099774, 0.0},
};

static const double TS_B[7] = {0.09646076681806523, 0.01, 0.4798896504144996, 1.379008574103742, -3.290069515436081, 2.324710524099774, 0.0};

/* TS_B minus the embedded 4th-order weights: the local error estimate is h sum_j TS_E[j] K_j. */
static const double TS_E[7] = {0.0017800110522257714, 0.0008164344596567469, -0.007880878010261995, 0.1447110071732629, -0.5823571654525552, 0.45808210592918697, -0.015151515151515152};

static const double TS_R[7][4] = {
    {1.0, -2.763706197274826, 2.9132554618219126, -1.0530884977290216},
    {0.0, 0.13169999999999998, -0.2234, 0.1017},
    {0.0, 3.930296236894751, -5.941033872131505, 2.490627285651253},
    {0.0, -12.411077166933676, 30.338188630282318, -16.548102889244902},
    {0.0, 37.50931341651104, -88.1789048947664, 47.37952196281928},
    {0.0, -27.896526289197286, 65.09189467479368, -34.87065786149661},
    {0.0, 1.5, -4.0, 2.5},
};

#endif
