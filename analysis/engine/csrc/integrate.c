/* The simulation core: DOP853, Tsit5 and RK4 over the generated model, with dense output,
 * uniform sampling, running maxima, switching surfaces and the variational equations.
 *
 * Included after the generated model source (see analysis/engine/native.py), so the
 * model's static functions inline into the stage loops.
 *
 * Augmented state z = (y, Phi, s): the NSTATE state components, then the NSTATE x k
 * tangent block (row-major) and the running integral s of trace J (both only when k > 0).
 * The error test is the state components', except that a step whose error estimate of a
 * tangent vector exceeds run->tangent_tol of that vector's norm is rejected as well (and the
 * tangent's error sizes the steps after it while it stays the larger): a run that test never
 * rejects is step for step the run without it (tangent_tol = 0); a state at rest within atol,
 * whose steps the state's test lets grow to the segment's length, gets steps its tangent
 * vectors can be integrated on.
 *
 * Switching surfaces (run->events = 1, DOP853 and Tsit5): g_i(t, y) = 0 from model_switches.
 *  - A branch switch (i < MODEL_NBRANCH) selects between two smooth expressions of the
 *    vector field (an asymmetric damper's rebound and compression, a tyre in or out of
 *    contact, a travel stop engaged or not). Within a step the branch is frozen (bit i of
 *    `mode`), so the step integrates a smooth extension; when g_i changes sign inside an
 *    accepted step, the crossing is located on the dense output (DOP853's 7th-order, Tsit5's
 *    4th-order) and the step is
 *    CUT there, and the next step starts on the other branch.
 *  - A landing switch (bit i of MODEL_LAND_MASK) has no smooth extension across it
 *    (sgn(D)|D|^n at D = 0): a step that crosses it is redone to END on the crossing
 *    (located on the dense output, then approached by a shortened step).
 *  A switch may be both (a tyre's touch-down: the contact force has |D|^n in it): it is
 *  landed on, then its branch flips. Where the vector field jumps (bit i of MODEL_JUMP_MASK)
 *  the tangent vectors are multiplied by the saltation matrix
 *      S = I + (f+ - f-) grad g^T / (grad g . f- + dg/dt)
 *  and log|det S| is added to the trace integral, so that the sum of the exponents stays
 *  the time average of the volume growth. Where it is continuous, S = I.
 */
#include <float.h>
#include <math.h>
#include <string.h>

#include "integrate.h"
#include "dop853_tableau.h"
#include "tsit5_tableau.h"

/* Fully unrolled loops over the tableau let the compiler drop its zero entries. */
#if defined(__GNUC__) && !defined(__clang__)
#define HC_UNROLL _Pragma("GCC unroll 16")
#elif defined(__clang__)
#define HC_UNROLL _Pragma("clang loop unroll(full)")
#else
#define HC_UNROLL
#endif

#define NS MODEL_NSTATE
#define ZMAX (NS + NS * NS + 1)
#define NSW (MODEL_NSWITCH > 0 ? MODEL_NSWITCH : 1)

int hc_nstate(void) { return MODEL_NSTATE; }
int hc_nparam(void) { return MODEL_NPARAM; }
int hc_nwork(void) { return MODEL_NWORK; }
int hc_nderived(void) { return MODEL_NDERIVED; }
int hc_nswitch(void) { return MODEL_NSWITCH; }
int hc_noutput(void) { return MODEL_NOUTPUT; }
void hc_prepare(const double *p, double *w) { model_prepare(p, w); }
void hc_rhs(double t, const double *y, const double *w, double *dy)
{
    unsigned unused = 0;
    model_rhs(t, y, w, HC_PHYSICAL, &unused, dy);
}
void hc_jac(double t, const double *y, const double *w, double *jac)
{
    unsigned unused = 0;
    model_jac(t, y, w, HC_PHYSICAL, &unused, jac);
}
void hc_rhs_jmul(double t, const double *y, const double *w, int k, const double *phi,
                 double *dy, double *dphi, double *trace)
{
    unsigned unused = 0;
    model_rhs_jmul(t, y, w, HC_PHYSICAL, &unused, k, phi, dy, dphi, trace);
}
void hc_switches(double t, const double *y, const double *w, double *g) { model_switches(t, y, w, g); }
void hc_switch_gradients(double t, const double *y, const double *w, double *grad, double *dgdt)
{
    model_switch_gradients(t, y, w, grad, dgdt);
}
void hc_singular(double t, const double *y, const double *w, double *b, double *n) { model_singular(t, y, w, b, n); }
void hc_derived(const double *p, double *out) { model_derived(p, out); }
void hc_outputs(double t, const double *y, const double *w, double *out) { model_outputs(t, y, w, out); }
void hc_outputs_many(long n, const double *t, const double *y, const double *w, double *out)
{
    for (long i = 0; i < n; ++i) model_outputs(t[i], y + (size_t)i * MODEL_NSTATE, w, out + (size_t)i * MODEL_NOUTPUT);
}

/* ------------------------------------------------------------ the system ------ */

/* The leading non-smooth part of the solution near spring crossings (subtract_singular).
 *
 * Near a zero crossing of spring i at t_c the vector field is f = ... + b_i spow(g_i, n_i)
 * (model_singular), and g_i = v tau + O(tau^2) with tau = t - t_c, so f carries the forcing
 * beta sgn(tau)|tau|^n, beta = b_i sgn(v)|v|^n, and the solution its response. A step
 * integrates u = y - Pi with Pi(tau) = beta Phi1(tau) + J beta Phi2(tau), J the Jacobian at
 * the crossing, Phi1 = |tau|^(n+1)/(n+1) and Phi2 = sgn(tau)|tau|^(n+2) / ((n+1)(n+2)):
 * Phi1' = sgn(tau)|tau|^n and Phi2' = Phi1 on both sides of the crossing. Phi1 removes the
 * forcing from u' = f(t, u + Pi) - Pi'; what remains non-smooth is of order |tau|^(n+1):
 * J beta Phi1, which the Phi2 term removes, and gamma |tau|^(n+1) from the curvature of g
 * and the change of b_i along the flow (next_order), which gamma Psi1 + J gamma Psi2 remove
 * (Psi1 = sgn(tau)|tau|^(n+2)/(n+2), Psi2 = |tau|^(n+3)/((n+2)(n+3))). Without that next
 * order the error stopped following the tolerance below rtol 1e-7 (the residual misled
 * DOP853's error estimate over the longer steps). So u is smoother than y by more than one
 * power of |tau|, and the steps that approach and leave the crossing can be longer at the
 * same error. Pi is exact bookkeeping (y = u + Pi at every stage and sample); only the
 * smoothness it buys is approximate.
 * A term is created when a step's landing target on spring i is known (the approach, from
 * the dense output the target was located on), kept across the landing with its crossing
 * time refined by Newton from the landed state (the departure), and dropped once the steps
 * have grown beyond its distance from the crossing. Changing the terms never needs a new
 * evaluation: the first stage K[0] = f - Pi' is carried across (carry_first_stage).
 *
 * Opt-in (Solver(singular=True)): the error still follows the tolerance less closely than
 * without the terms (the convergence ladder and the bench's work-precision rows show both),
 * and it is not applied when tangent vectors are carried (subtracting). */
#define MAXSING 4
typedef struct {
    int n;                     /* active terms */
    int sw[MAXSING];           /* their switch */
    double tc[MAXSING];        /* crossing time */
    double expo[MAXSING];      /* n_i */
    int quarters[MAXSING];     /* quarters_of(n_i) */
    double inv1[MAXSING], inv2[MAXSING]; /* 1/(n+1), 1/(n+2) */
    double rate[MAXSING];      /* v = dg_i/dt at the crossing */
    double beta[MAXSING][NS];  /* b_i sgn(v)|v|^n */
    double jbeta[MAXSING][NS]; /* J beta */
    double gamma[MAXSING][NS]; /* the next order: sgn(v)|v|^n (b_i n a / (2 v) + db_i/dt) */
    double jgamma[MAXSING][NS]; /* J gamma */
    double inv3[MAXSING];      /* 1/(n+3) */
} singular_t;

/* n as a whole number of quarters from 1 to 12 (a^n then takes two square roots), else 0. */
static inline int quarters_of(double n)
{
    const double q = 4.0 * n;
    return (q == floor(q) && q >= 1.0 && q <= 12.0) ? (int)q : 0;
}

/* a^n, with `quarters` = quarters_of(n) (pow is several times slower than the square roots). */
static inline double quarter_power(double a, double n, int quarters)
{
    if (quarters == 0) return pow(a, n);
    const double r = sqrt(sqrt(a));
    double out = r;
    for (int q = 1; q < quarters; ++q) out *= r;
    return out;
}

/* Pi(t) and Pi'(t) of the active terms, added to pi and dpi (either may be NULL). */
static void singular_offset(const singular_t *S, double t, double *pi, double *dpi)
{
    for (int j = 0; j < S->n; ++j) {
        const double tau = t - S->tc[j], a = fabs(tau);
        const double an = quarter_power(a, S->expo[j], S->quarters[j]);
        const double phi0 = copysign(an, tau), phi1 = an * a * S->inv1[j];
        const double phi2 = copysign(phi1 * a * S->inv2[j], tau);
        const double psi0 = an * a, psi1 = copysign(psi0 * a * S->inv2[j], tau);
        const double psi2 = psi0 * a * a * S->inv2[j] * S->inv3[j];
        const double *beta = S->beta[j], *jbeta = S->jbeta[j], *gamma = S->gamma[j], *jgamma = S->jgamma[j];
        if (pi)
            for (int i = 0; i < NS; ++i) pi[i] += beta[i] * phi1 + jbeta[i] * phi2 + gamma[i] * psi1 + jgamma[i] * psi2;
        if (dpi)
            for (int i = 0; i < NS; ++i) dpi[i] += beta[i] * phi0 + jbeta[i] * phi1 + gamma[i] * psi0 + jgamma[i] * psi1;
    }
}

typedef struct {
    const double *w;
    int k;              /* tangent vectors */
    int m;              /* length of z */
    unsigned *mismatch; /* branches seen on the other side of their frozen value */
    const singular_t *sing; /* the terms subtracted (NULL or none active: z holds y itself) */
} system_t;

/* dz = f(t, z) (with the tangent block when k > 0); with singular terms active z holds
 * u = y - Pi(t) and dz = f(t, u + Pi) - Pi' (the tangent block sees y). `width` NS: the
 * state components only. */
static inline void system_rhs(const system_t *s, double t, const double *z, unsigned mode, double *dz, int width)
{
    const int shifted = s->sing != NULL && s->sing->n > 0;
    double y[NS], dpi[NS];
    if (shifted) {
        for (int i = 0; i < NS; ++i) y[i] = z[i], dpi[i] = 0.0;
        singular_offset(s->sing, t, y, dpi);
    }
    const double *state = shifted ? y : z;
    if (s->k == 0 || width == NS)
        model_rhs(t, state, s->w, mode, s->mismatch, dz);
    else
        model_rhs_jmul(t, state, s->w, mode, s->mismatch, s->k, z + NS, dz, dz + NS, dz + NS + NS * s->k);
    if (shifted)
        for (int i = 0; i < NS; ++i) dz[i] -= dpi[i];
}

static inline void aug_rhs(const system_t *s, double t, const double *z, unsigned mode, double *dz)
{
    if (s->sing != NULL && s->sing->n > 0)
        system_rhs(s, t, z, mode, dz, s->m);
    else if (s->k == 0)
        model_rhs(t, z, s->w, mode, s->mismatch, dz);
    else
        model_rhs_jmul(t, z, s->w, mode, s->mismatch, s->k, z + NS, dz, dz + NS, dz + NS + NS * s->k);
}

static inline int state_finite(const double *z)
{
    for (int i = 0; i < NS; ++i)
        if (!isfinite(z[i])) return 0;
    return 1;
}

static inline int within_bound(const hc_run *run, const double *z)
{
    if (!(run->state_bound > 0.0)) return 1;
    for (int i = 0; i < NS; ++i)
        if (fabs(z[i]) > run->state_bound) return 0;
    return 1;
}

static inline int is_branch(int i) { return i < MODEL_NBRANCH; }
static inline int is_landing(int i) { return (int)((MODEL_LAND_MASK >> i) & 1u); }
static inline int is_jump(int i) { return (int)((MODEL_JUMP_MASK >> i) & 1u); }

static void log_step(hc_run *run, double t, double h, int kind, int sw)
{
    if (run->step_log == NULL || run->n_step_log >= run->step_log_cap) return;
    double *row = run->step_log + (size_t)run->n_step_log * 4;
    row[0] = t, row[1] = h, row[2] = kind, row[3] = sw;
    run->n_step_log++;
}

/* ---------------------------------------------------------- interpolants ------ */

enum interp_kind {
    INTERP_DOP853 = 0, /* DOP853's 7th-order dense output (3 extra stages) */
    INTERP_HERMITE = 1, /* cubic Hermite from the values and slopes at both ends (RK4) */
    INTERP_TSIT5 = 2   /* Tsit5's free 4th-order dense output (no extra stage) */
};

/* The interpolant over one step; F holds the coefficients of the first `width` components
 * (DOP853's dense-output vectors, or Tsit5's h K_j). */
typedef struct {
    enum interp_kind kind;
    int width;
    double t_old, h;
    const double *y_old, *y_new;
    double F[7][ZMAX];
    const double *f_old, *f_new; /* Hermite */
    const singular_t *sing;      /* the step integrated u = y - Pi: evaluations add Pi back */
    singular_t sing_step;        /* the terms as they were over this step (sing points here) */
} interp_t;

static void interp_eval(const interp_t *it, double t, double *out, int width)
{
    const double x = (t - it->t_old) / it->h;
    if (it->kind == INTERP_DOP853) {
        for (int i = 0; i < width; ++i) {
            double v = 0.0;
            for (int r = 0; r < 7; ++r) {
                v += it->F[6 - r][i];
                v *= (r % 2 == 0) ? x : 1.0 - x;
            }
            out[i] = it->y_old[i] + v;
        }
        if (it->sing != NULL && it->sing->n > 0) singular_offset(it->sing, t, out, NULL);
    } else if (it->kind == INTERP_TSIT5) {
        double b[7];
        for (int j = 0; j < 7; ++j)
            b[j] = x * (TS_R[j][0] + x * (TS_R[j][1] + x * (TS_R[j][2] + x * TS_R[j][3])));
        for (int i = 0; i < width; ++i) {
            double v = 0.0;
            for (int j = 0; j < 7; ++j) v += b[j] * it->F[j][i];
            out[i] = it->y_old[i] + v;
        }
        if (it->sing != NULL && it->sing->n > 0) singular_offset(it->sing, t, out, NULL);
    } else {
        const double x2 = x * x, x3 = x2 * x;
        const double h00 = 2 * x3 - 3 * x2 + 1, h10 = x3 - 2 * x2 + x;
        const double h01 = -2 * x3 + 3 * x2, h11 = x3 - x2;
        for (int i = 0; i < width; ++i)
            out[i] = h00 * it->y_old[i] + h10 * it->h * it->f_old[i] + h01 * it->y_new[i]
                   + h11 * it->h * it->f_new[i];
    }
}

/* The interpolant's step and terms (shared by the dense outputs of both adaptive methods). */
static void interp_begin(const system_t *s, interp_t *it, enum interp_kind kind, const double *z,
                         const double *znew, double t, double h, int width)
{
    it->kind = kind;
    it->sing = NULL;
    if (s->sing != NULL && s->sing->n > 0) { /* a copy: the terms may change before it is read */
        it->sing_step = *s->sing;
        it->sing = &it->sing_step;
    }
    it->width = width;
    it->t_old = t;
    it->h = h;
    it->y_old = z;
    it->y_new = znew;
}

/* Extra stages 13..15 of DOP853 and the dense-output coefficients for the first `width`
 * components (NS for sampling; the whole z when a step is cut at an event). */
static void dop853_dense(const system_t *s, interp_t *it, double K[16][ZMAX], const double *z,
                         const double *znew, double t, double h, unsigned mode, int width, hc_run *run)
{
    double ztmp[ZMAX];
    for (int st = 13; st < 16; ++st) {
        for (int i = 0; i < width; ++i) {
            double acc = 0.0;
            for (int j = 0; j < st; ++j) acc += DOP_A[st][j] * K[j][i];
            ztmp[i] = z[i] + h * acc;
        }
        if (width == NS)
            system_rhs(s, t + DOP_C[st] * h, ztmp, mode, K[st], NS);
        else
            aug_rhs(s, t + DOP_C[st] * h, ztmp, mode, K[st]);
    }
    run->n_rhs += 3;
    interp_begin(s, it, INTERP_DOP853, z, znew, t, h, width);
    for (int i = 0; i < width; ++i) {
        const double dy = znew[i] - z[i];
        it->F[0][i] = dy;
        it->F[1][i] = h * K[0][i] - dy;
        it->F[2][i] = 2.0 * dy - h * (K[12][i] + K[0][i]);
        for (int r = 0; r < 4; ++r) {
            double acc = 0.0;
            for (int j = 0; j < 16; ++j) acc += DOP_D[r][j] * K[j][i];
            it->F[3 + r][i] = h * acc;
        }
    }
}

/* Tsit5's dense output needs no extra stage: F[j] = h K_j over the first `width` components
 * (the stages already cover the whole z). */
static void tsit5_dense(const system_t *s, interp_t *it, double K[16][ZMAX], const double *z,
                        const double *znew, double t, double h, int width)
{
    interp_begin(s, it, INTERP_TSIT5, z, znew, t, h, width);
    for (int j = 0; j < 7; ++j)
        for (int i = 0; i < width; ++i) it->F[j][i] = h * K[j][i];
}

/* ------------------------------------------------------------- observers ------ */

/* Grid times within a few ulp of a step end belong to that step. */
static inline double time_slack(double t) { return 8.0 * DBL_EPSILON * fmax(fabs(t), 1.0); }
static inline double sample_time(const hc_run *run) { return run->sample_t0 + run->n_samples * run->sample_dt; }
static inline double max_time(const hc_run *run) { return run->max_t0 + run->n_max_points * run->max_dt; }

static int observers_pending(const hc_run *run, double t_new)
{
    const double limit = t_new + time_slack(t_new);
    return (run->n_samples < run->sample_n && sample_time(run) <= limit)
        || (run->n_max_points < run->max_n && max_time(run) <= limit);
}

static inline void update_max(hc_run *run, const double *y)
{
    for (int i = 0; i < NS; ++i)
        if (fabs(y[i]) > run->maxabs[i]) run->maxabs[i] = fabs(y[i]);
}

/* Whether rows [a, a + m) and [b, b + m) of the samples agree to tol * scale, state by state. */
static int rows_agree(const hc_run *run, long a, long b, long m, const double *tol)
{
    for (long r = 0; r < m; ++r) {
        const double *u = run->samples + (size_t)(a + r) * NS, *v = run->samples + (size_t)(b + r) * NS;
        for (int i = 0; i < NS; ++i)
            if (fabs(u[i] - v[i]) > tol[i]) return 0;
    }
    return 1;
}

/* The smallest period m <= repeat_max with the last m samples equal to the m before them (see
 * hc_run.repeat_max), or 0. The last row is compared first, the whole block only if it agrees. */
static int repeat_period(const hc_run *run)
{
    const long n = run->n_samples, span = 2L * run->repeat_max + 1;
    const long mmax = run->repeat_max < n / 2 ? run->repeat_max : n / 2;
    if (mmax < 1) return 0;
    double tol[NS];
    for (int i = 0; i < NS; ++i) tol[i] = 0.0;
    for (long r = n > span ? n - span : 0; r < n; ++r)
        for (int i = 0; i < NS; ++i) tol[i] = fmax(tol[i], fabs(run->samples[(size_t)r * NS + i]));
    for (int i = 0; i < NS; ++i) tol[i] = run->repeat_tol * (tol[i] + run->atol);
    for (long m = 1; m <= mmax; ++m)
        if (rows_agree(run, n - 1, n - 1 - m, 1, tol) && rows_agree(run, n - m, n - 2 * m, m, tol)) return (int)m;
    return 0;
}

/* Record the grid points in (t_old, t_new] from the interpolant (or y at t0 when it == NULL). */
static void observe(hc_run *run, const interp_t *it, double t_new, const double *y_now)
{
    const double limit = t_new + time_slack(t_new);
    double y[NS];
    while (run->n_samples < run->sample_n && sample_time(run) <= limit) {
        double *row = run->samples + (size_t)run->n_samples * NS;
        const double ts = sample_time(run);
        if (it == NULL || ts >= t_new)
            memcpy(row, y_now, sizeof(double) * NS);
        else
            interp_eval(it, ts, row, NS);
        run->n_samples++;
        if (run->repeat_max > 0 && !run->repeated) run->repeated = repeat_period(run);
    }
    while (run->n_max_points < run->max_n && max_time(run) <= limit) {
        const double ts = max_time(run);
        if (it == NULL || ts >= t_new)
            update_max(run, y_now);
        else {
            interp_eval(it, ts, y, NS);
            update_max(run, y);
        }
        run->n_max_points++;
    }
}

/* ------------------------------------------------------ tangent vectors ------ */

/* Modified Gram-Schmidt, applied twice ("twice is enough"), on the k columns of the NS x k block. */
static int orthonormalise(double *phi, int k, double *log_r)
{
    for (int j = 0; j < k; ++j) {
        for (int pass = 0; pass < 2; ++pass) {
            for (int c = 0; c < j; ++c) {
                double r = 0.0;
                for (int i = 0; i < NS; ++i) r += phi[i * k + c] * phi[i * k + j];
                for (int i = 0; i < NS; ++i) phi[i * k + j] -= r * phi[i * k + c];
            }
        }
        double norm = 0.0;
        for (int i = 0; i < NS; ++i) norm += phi[i * k + j] * phi[i * k + j];
        norm = sqrt(norm);
        if (!(norm > 0.0) || !isfinite(norm)) return 0;
        for (int i = 0; i < NS; ++i) phi[i * k + j] /= norm;
        log_r[j] += log(norm);
    }
    return 1;
}

/* QR of the tangent block when a re-orthonormalisation time has passed (or when forced).
 * Returns 0 on failure, 1 if nothing changed, 2 if the block changed. */
static int maybe_orthonormalise(hc_run *run, double *z, double t, int force, long *qr_index)
{
    if (run->k == 0 || isinf(run->qr_dt)) return 1; /* qr_dt = inf: keep Phi raw (monodromy) */
    const long due = (long)floor((t - run->qr_t0) / run->qr_dt + 1e-9);
    if (!force && due <= *qr_index) return 1;
    if (!orthonormalise(z + NS, run->k, run->log_r)) return 0;
    if (due > *qr_index) *qr_index = due;
    if (run->n_history < run->history_cap) {
        double *row = run->history + (size_t)run->n_history * (1 + run->k);
        row[0] = t;
        for (int j = 0; j < run->k; ++j) row[1 + j] = run->log_r[j];
        run->n_history++;
    }
    return 2;
}

/* The saltation matrix of switch i at (t, z), where the branch bits change from mode_before
 * to mode_after, applied to the tangent block; log|det S| joins the trace integral. */
static void apply_saltation(const system_t *s, hc_run *run, int i, double t, double *z, unsigned mode_before,
                            unsigned mode_after)
{
    if (s->k == 0 || !is_jump(i)) return;
    double f_before[NS], f_after[NS], grad[NSW * NS], dgdt[NSW];
    model_rhs(t, z, s->w, mode_before, s->mismatch, f_before);
    model_rhs(t, z, s->w, mode_after, s->mismatch, f_after);
    model_switch_gradients(t, z, s->w, grad, dgdt);
    run->n_rhs += 2;
    const double *g = grad + (size_t)i * NS;
    double dot_before = dgdt[i], dot_after = dgdt[i];
    for (int j = 0; j < NS; ++j) {
        dot_before += g[j] * f_before[j];
        dot_after += g[j] * f_after[j];
    }
    if (dot_before == 0.0) return; /* a grazing crossing: the saltation is undefined; leave Phi */
    double *phi = z + NS;
    for (int c = 0; c < s->k; ++c) {
        double proj = 0.0;
        for (int j = 0; j < NS; ++j) proj += g[j] * phi[j * s->k + c];
        const double scale = proj / dot_before;
        for (int j = 0; j < NS; ++j) phi[j * s->k + c] += (f_after[j] - f_before[j]) * scale;
    }
    z[NS + NS * s->k] += log(fabs(dot_after / dot_before));
    run->n_jumps++;
}

static void load_z(const hc_run *run, const double *y, double *z)
{
    memcpy(z, y, sizeof(double) * NS);
    if (run->k > 0) {
        memcpy(z + NS, run->phi, sizeof(double) * NS * run->k);
        z[NS + NS * run->k] = 0.0;
    }
}

static void unpack(hc_run *run, const double *z, double *y)
{
    memcpy(y, z, sizeof(double) * NS);
    if (run->k > 0) {
        memcpy(run->phi, z + NS, sizeof(double) * NS * run->k);
        run->trace_integral += z[NS + NS * run->k];
    }
}

static int check_input(const hc_run *run, double t0, double t_end)
{
    if (!(t_end > t0) || !isfinite(t0) || !isfinite(t_end)) return 0;
    if (run->k < 0 || run->k > NS) return 0;
    if (run->k > 0 && !(run->qr_dt > 0.0)) return 0;
    if (run->sample_n > 0 && !(run->sample_dt > 0.0)) return 0;
    if (run->max_n > 0 && !(run->max_dt > 0.0)) return 0;
    if (run->method == HC_RK4 && !(run->h > 0.0)) return 0;
    if (run->method != HC_RK4 && (!(run->rtol > 0.0) || !(run->atol > 0.0))) return 0;
    if (run->max_steps_per_period > 0 && !(run->period > 0.0)) return 0;
    return run->method == HC_RK4 || run->method == HC_DOP853 || run->method == HC_TSIT5;
}

/* ---------------------------------------------------- switching surfaces ------ */

/* Switch i is "on" (positive side): for a damper, in rebound (v >= 0). */
static inline int on_side(double g) { return g >= 0.0; }

static double switch_on_interpolant(const interp_t *it, const system_t *s, int i, double theta)
{
    double y[NS], g[NSW];
    interp_eval(it, it->t_old + theta * it->h, y, NS);
    model_switches(it->t_old + theta * it->h, y, s->w, g);
    return g[i];
}

/* Bracket the first crossing of g_i out of the side `expected` along the interpolant.
 * A crossing counts only after g_i has been strictly on that side, so a step that starts
 * on the surface (g_i = 0, e.g. right after a cut) is not mistaken for a crossing at its
 * start, and a dip that leaves and returns within the step is found by the scan.
 * Returns 1 with [a, b] bracketing the crossing, 2 if g_i is never on the expected side
 * (the branch is wrong from the start), 0 if no crossing is seen. */
static int bracket_crossing(const interp_t *it, const system_t *s, int i, int expected, double g0, double g1,
                            double *a, double *b, double *fa, double *fb)
{
    enum { SCAN = 24 };
    const int entered_at_start = g0 != 0.0 && on_side(g0) == expected;
    if (entered_at_start && on_side(g1) != expected) { /* the common case: one crossing */
        *a = 0.0, *b = 1.0, *fa = g0, *fb = g1;
        return 1;
    }
    int entered = entered_at_start;
    double prev = 0.0, fprev = g0;
    for (int j = 1; j <= SCAN; ++j) {
        const double theta = (double)j / SCAN;
        const double gj = j == SCAN ? g1 : switch_on_interpolant(it, s, i, theta);
        if (on_side(gj) == expected && gj != 0.0) {
            entered = 1;
        } else if (on_side(gj) != expected && entered) {
            *a = prev, *b = theta, *fa = fprev, *fb = gj;
            return 1;
        }
        prev = theta;
        fprev = gj;
    }
    return entered ? 0 : 2;
}

/* Root of g_i along the interpolant in [a, b] (Illinois), given its values at both ends, to the
 * resolution of t (with run->roots_to_resolution): a bracket of 8 ulp of the step's end time is
 * as fine as the crossing time t_old + theta h can be represented (and below h_tiny, so a crossing
 * that close to the step's start still counts as one at the start); nearer the root the sign of
 * g_i is rounding noise, on which Illinois falls back to bisection. Without it, to a bracket of
 * 1e-14 of the step (the bench's bench_levers.csv measures both). */
static double locate(const hc_run *run, const interp_t *it, const system_t *s, int i, double a, double b, double fa,
                     double fb)
{
    double y[NS], g[NSW];
    int side = 0;
    if (on_side(fa) == on_side(fb)) return a; /* the start is already past: crossing at the start */
    const double t_far = fmax(fabs(it->t_old), fabs(it->t_old + it->h));
    const double ulp = nextafter(t_far, INFINITY) - t_far;
    const double resolution = run->roots_to_resolution ? fmax(1e-14, 8.0 * ulp / fabs(it->h)) : 1e-14;
    for (int iter = 0; iter < 100 && b - a > resolution; ++iter) {
        double c = (fa * b - fb * a) / (fa - fb);
        if (!(c > a && c < b)) c = 0.5 * (a + b);
        interp_eval(it, it->t_old + c * it->h, y, NS);
        model_switches(it->t_old + c * it->h, y, s->w, g);
        const double fc = g[i];
        if (fc == 0.0) return c;
        if (on_side(fc) == on_side(fa)) {
            a = c;
            fa = fc;
            if (side == -1) fb *= 0.5;
            side = -1;
        } else {
            b = c;
            fb = fc;
            if (side == 1) fa *= 0.5;
            side = 1;
        }
    }
    return b; /* the first point known to lie past the crossing */
}

/* The side switch i is expected on during a step: its frozen branch, or its last known side. */
static inline int expected_side(int i, unsigned mode, const int *side)
{
    return is_branch(i) ? (int)((mode >> i) & 1u) : side[i];
}

/* ------------------------------------------------- DOP853 and Tsit5 ------ */

static double rms_scaled(const double *v, const double *z, double rtol, double atol)
{
    double s = 0.0;
    for (int i = 0; i < NS; ++i) {
        const double q = v[i] / (atol + rtol * fabs(z[i]));
        s += q * q;
    }
    return sqrt(s / NS);
}

/* Hairer, Norsett & Wanner (1993), Sec. II.4: starting step size. */
static double initial_step(const system_t *s, double t0, const double *z, const double *f0, double span,
                           double rtol, double atol, unsigned mode, double expo)
{
    const double d0 = rms_scaled(z, z, rtol, atol), d1 = rms_scaled(f0, z, rtol, atol);
    double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, span);
    double y1[NS], f1[NS], df[NS];
    for (int i = 0; i < NS; ++i) y1[i] = z[i] + h0 * f0[i];
    model_rhs(t0 + h0, y1, s->w, mode, s->mismatch, f1);
    for (int i = 0; i < NS; ++i) df[i] = f1[i] - f0[i];
    const double d2 = rms_scaled(df, z, rtol, atol) / h0;
    const double h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / fmax(d1, d2), expo);
    return fmin(fmin(100.0 * h0, h1), span);
}

/* Stages 1..11, the new state and stage 12 = f(t_new, z_new) (first same as last), over the
 * first `m` components of z. Zero entries of the tableau are skipped (adding 0 * K is exact, so
 * the sums are unchanged); with m = NS a compile-time constant the loops unroll. */
static inline void dop853_stages_m(const system_t *s, double t, double h, double t_new, const double *z,
                                   double K[16][ZMAX], double *znew, unsigned mode, int m)
{
    double ztmp[ZMAX];
    HC_UNROLL
    for (int st = 1; st < 12; ++st) {
        for (int i = 0; i < m; ++i) {
            double acc = 0.0;
            HC_UNROLL
            for (int j = 0; j < st; ++j)
                if (DOP_A[st][j] != 0.0) acc += DOP_A[st][j] * K[j][i];
            ztmp[i] = z[i] + h * acc;
        }
        aug_rhs(s, t + DOP_C[st] * h, ztmp, mode, K[st]);
    }
    for (int i = 0; i < m; ++i) {
        double acc = 0.0;
        HC_UNROLL
        for (int j = 0; j < 12; ++j)
            if (DOP_B[j] != 0.0) acc += DOP_B[j] * K[j][i];
        znew[i] = z[i] + h * acc;
    }
    aug_rhs(s, t_new, znew, mode, K[12]);
}

static void dop853_stages(const system_t *s, double t, double h, double t_new, const double *z, double K[16][ZMAX],
                          double *znew, unsigned mode, hc_run *run)
{
    if (s->m == NS)
        dop853_stages_m(s, t, h, t_new, z, K, znew, mode, NS);
    else
        dop853_stages_m(s, t, h, t_new, z, K, znew, mode, s->m);
    run->n_rhs += 12;
}

/* Tsit5: stages 1..5, the new state and stage 6 = f(t_new, z_new) (first same as last). */
static inline void tsit5_stages_m(const system_t *s, double t, double h, double t_new, const double *z,
                                  double K[16][ZMAX], double *znew, unsigned mode, int m)
{
    double ztmp[ZMAX];
    HC_UNROLL
    for (int st = 1; st < 6; ++st) {
        for (int i = 0; i < m; ++i) {
            double acc = 0.0;
            HC_UNROLL
            for (int j = 0; j < st; ++j) acc += TS_A[st][j] * K[j][i];
            ztmp[i] = z[i] + h * acc;
        }
        aug_rhs(s, t + TS_C[st] * h, ztmp, mode, K[st]);
    }
    for (int i = 0; i < m; ++i) {
        double acc = 0.0;
        HC_UNROLL
        for (int j = 0; j < 6; ++j) acc += TS_B[j] * K[j][i];
        znew[i] = z[i] + h * acc;
    }
    aug_rhs(s, t_new, znew, mode, K[6]);
}

static void tsit5_stages(const system_t *s, double t, double h, double t_new, const double *z, double K[16][ZMAX],
                         double *znew, unsigned mode, hc_run *run)
{
    if (s->m == NS)
        tsit5_stages_m(s, t, h, t_new, z, K, znew, mode, NS);
    else
        tsit5_stages_m(s, t, h, t_new, z, K, znew, mode, s->m);
    run->n_rhs += 6;
}

/* Tsit5's error measure (the embedded 4th-order solution's difference), on the state
 * components, in the same RMS norm as DOP853's. */
static double tsit5_error(double K[16][ZMAX], const double *z, const double *znew, double h, double rtol,
                          double atol)
{
    double err = 0.0;
    for (int i = 0; i < NS; ++i) {
        const double sc = atol + rtol * fmax(fabs(z[i]), fabs(znew[i]));
        double e = 0.0;
        HC_UNROLL
        for (int j = 0; j < 7; ++j) e += TS_E[j] * K[j][i];
        err += (e / sc) * (e / sc);
    }
    return fabs(h) * sqrt(err / NS);
}

/* DOP853's error measure (5th and 3rd order estimates combined), on the state components. */
static double dop853_error(double K[16][ZMAX], const double *z, const double *znew, double h, double rtol,
                           double atol)
{
    double err5 = 0.0, err3 = 0.0;
    for (int i = 0; i < NS; ++i) {
        const double sc = atol + rtol * fmax(fabs(z[i]), fabs(znew[i]));
        double e5 = 0.0, e3 = 0.0;
        HC_UNROLL
        for (int j = 0; j < 13; ++j) {
            if (DOP_E5[j] != 0.0) e5 += DOP_E5[j] * K[j][i];
            if (DOP_E3[j] != 0.0) e3 += DOP_E3[j] * K[j][i];
        }
        err5 += (e5 / sc) * (e5 / sc);
        err3 += (e3 / sc) * (e3 / sc);
    }
    return (err5 == 0.0 && err3 == 0.0) ? 0.0 : fabs(h) * err5 / sqrt((err5 + 0.01 * err3) * NS);
}

/* The largest error estimate of the k tangent vectors over tol times each vector's RMS norm,
 * by the method's own error formula (the estimate is linear in the stages: e_ij = sum_q
 * E[q] K[q][NS + i k + j]). */
static double tangent_error(const double K[16][ZMAX], const double *z, double h, double tol, int k, int method)
{
    double worst = 0.0;
    for (int j = 0; j < k; ++j) {
        double norm = 0.0, sum_a = 0.0, sum_b = 0.0;
        for (int i = 0; i < NS; ++i) norm += z[NS + i * k + j] * z[NS + i * k + j];
        const double sc = tol * sqrt(norm / NS);
        if (!(sc > 0.0)) continue;
        for (int i = 0; i < NS; ++i) {
            const int c = NS + i * k + j;
            double a = 0.0, b = 0.0;
            if (method == HC_TSIT5) {
                HC_UNROLL
                for (int q = 0; q < 7; ++q) a += TS_E[q] * K[q][c];
            } else {
                HC_UNROLL
                for (int q = 0; q < 13; ++q) {
                    if (DOP_E5[q] != 0.0) a += DOP_E5[q] * K[q][c];
                    if (DOP_E3[q] != 0.0) b += DOP_E3[q] * K[q][c];
                }
            }
            sum_a += a * a;
            sum_b += b * b;
        }
        sum_a /= sc * sc; /* the RMS norm relative to sc */
        sum_b /= sc * sc;
        double e;
        if (method == HC_TSIT5)
            e = fabs(h) * sqrt(sum_a / NS);
        else
            e = (sum_a == 0.0 && sum_b == 0.0) ? 0.0 : fabs(h) * sum_a / sqrt((sum_a + 0.01 * sum_b) * NS);
        if (e > worst) worst = e;
    }
    return worst;
}

/* The state of one adaptive integration: everything the event handling reads and changes. */
typedef struct {
    system_t s;
    int method;             /* HC_DOP853 or HC_TSIT5 */
    double z[ZMAX], znew[ZMAX], K[16][ZMAX];
    double t, h;
    unsigned mode;          /* the frozen branches (or HC_PHYSICAL when events are off) */
    int side[NSW];          /* the last known side of every switch */
    int events;
    double target;          /* a landing crossing the next step should end on */
    int target_switch;
    int flips_in_place;     /* branch changes without progress, to stop a (non-generic) endless flip */
    interp_t it;
    int dense_ready;        /* it holds the interpolant of the current step (state components) */
    long qr_index;
    singular_t sing;        /* the singular terms subtracted (subtract_singular) */
    int approach[MAXSING];  /* term j belongs to the landing target ahead (else to a crossing behind) */
    double zu[ZMAX], znewu[ZMAX]; /* with terms active: the step's start and end in u = y - Pi */
    const double *zs;       /* the step's start as the stages see it: z, or zu */
    double *znews;          /* its end as the stages produce it: znew, or znewu */
    double tangent_err;     /* the last step's tangent error (tangent_error), 0 when not computed */
    int tangent_binding;    /* the tangent test rejected a step and still dominates the state's */
} dop_state;

/* The adaptive method behind four operations: the stages, the error, the dense output and
 * the first-same-as-last stage (K[12] of DOP853, K[6] of Tsit5), with the exponent 1/(q+1)
 * of the step-size rule for an error estimate of order q (7 and 4). */
static inline int fsal_stage(const dop_state *st) { return st->method == HC_TSIT5 ? 6 : 12; }
static inline double error_exponent(int method) { return method == HC_TSIT5 ? 1.0 / 5.0 : 1.0 / 8.0; }

static void method_stages(dop_state *st, hc_run *run, double t_new)
{
    if (st->method == HC_TSIT5)
        tsit5_stages(&st->s, st->t, st->h, t_new, st->zs, st->K, st->znews, st->mode, run);
    else
        dop853_stages(&st->s, st->t, st->h, t_new, st->zs, st->K, st->znews, st->mode, run);
}

static double method_error(dop_state *st, hc_run *run)
{
    const double err = st->method == HC_TSIT5 ? tsit5_error(st->K, st->z, st->znew, st->h, run->rtol, run->atol)
                                              : dop853_error(st->K, st->z, st->znew, st->h, run->rtol, run->atol);
    st->tangent_err = 0.0;
    if (st->s.k == 0 || !(run->tangent_tol > 0.0) || !(err <= 1.0)) return err;
    st->tangent_err = tangent_error(st->K, st->z, st->h, run->tangent_tol, st->s.k, st->method);
    if (!(st->tangent_err > 1.0)) return err; /* the tangents only reject: the state's test sizes the steps */
    run->n_tangent_rejected++;
    st->tangent_binding = 1;
    return st->tangent_err;
}

/* The error that sizes the next step after an accepted one: the state's, or, from a tangent
 * rejection on while the tangent error stays the larger, the tangent's (else the step would
 * grow tenfold into the next rejection). A run the tangent test never rejects is sized by the
 * state's error alone. */
static double sizing_error(dop_state *st, double err)
{
    if (!st->tangent_binding) return err;
    st->tangent_binding = st->tangent_err > err;
    return fmax(err, st->tangent_err);
}

/* The current step's interpolant over the first `width` components. */
static void method_dense(dop_state *st, hc_run *run, int width)
{
    if (st->method == HC_TSIT5)
        tsit5_dense(&st->s, &st->it, st->K, st->zs, st->znews, st->t, st->h, width);
    else
        dop853_dense(&st->s, &st->it, st->K, st->zs, st->znews, st->t, st->h, st->mode, width, run);
}

/* The step's start in the variable the stages integrate: y itself, or u = y - Pi(t). */
static void step_variables(dop_state *st)
{
    if (st->sing.n == 0) {
        st->zs = st->z;
        st->znews = st->znew;
        return;
    }
    double pi[NS] = {0.0};
    singular_offset(&st->sing, st->t, pi, NULL);
    memcpy(st->zu, st->z, sizeof(double) * st->s.m);
    for (int i = 0; i < NS; ++i) st->zu[i] -= pi[i];
    st->zs = st->zu;
    st->znews = st->znewu;
}

/* The step's end back in y: znew = u_new + Pi(t_new) (the tangent block is the same in both). */
static void step_end_state(dop_state *st, double t_new)
{
    if (st->znews == st->znew) return;
    memcpy(st->znew, st->znewu, sizeof(double) * st->s.m);
    singular_offset(&st->sing, t_new, st->znew, NULL);
}

/* K[0] = f(t, y) - Pi'(t) carried across a change of the terms without evaluating f again:
 * call with `before` = Pi'(t) of the terms before the change (singular_slope). */
static void singular_slope(const dop_state *st, double *dpi)
{
    for (int i = 0; i < NS; ++i) dpi[i] = 0.0;
    singular_offset(&st->sing, st->t, NULL, dpi);
}

/* f(t, y) at st->t from the first stage, K[0] + Pi'(t) (K[0] itself without terms). */
static void state_slope(const dop_state *st, double *f)
{
    singular_slope(st, f);
    for (int i = 0; i < NS; ++i) f[i] += st->K[0][i];
}

static void carry_first_stage(dop_state *st, const double *before)
{
    double after[NS];
    singular_slope(st, after);
    for (int i = 0; i < NS; ++i) st->K[0][i] += before[i] - after[i];
}

static void remove_term(singular_t *S, int *approach, int j)
{
    for (int k = j; k + 1 < S->n; ++k) {
        S->sw[k] = S->sw[k + 1], S->tc[k] = S->tc[k + 1], S->expo[k] = S->expo[k + 1];
        S->quarters[k] = S->quarters[k + 1], S->inv1[k] = S->inv1[k + 1], S->inv2[k] = S->inv2[k + 1];
        S->rate[k] = S->rate[k + 1];
        approach[k] = approach[k + 1];
        memcpy(S->beta[k], S->beta[k + 1], sizeof(double) * NS);
        memcpy(S->jbeta[k], S->jbeta[k + 1], sizeof(double) * NS);
        memcpy(S->gamma[k], S->gamma[k + 1], sizeof(double) * NS);
        memcpy(S->jgamma[k], S->jgamma[k + 1], sizeof(double) * NS);
        S->inv3[k] = S->inv3[k + 1];
    }
    S->n--;
}

/* The term of spring switch i at its crossing near tc, from the state y there (replacing any
 * term of i). The crossing time is refined by one Newton step on g_i; the first stage K[0]
 * (at st->t) follows. Returns 1 if the terms changed. */
/* Term j's next order, from the curvature a = d^2 g_i/dt^2 of the switching function and the
 * rate db_i/dt along the flow at the crossing (central differences along f, which cancel the
 * flow's curvature): gamma = sgn(v)|v|^n (b_i n a / (2 v) + db_i/dt), the coefficient of
 * |tau|^(n+1) that g_i = v tau + a tau^2 / 2 and b_i + tau db_i/dt add to the forcing. */
static void next_order(dop_state *st, hc_run *run, int j, const double *y, const double *f)
{
    singular_t *S = &st->sing;
    const int i = S->sw[j];
    const double tc = S->tc[j], v = S->rate[j], n = S->expo[j];
    const double eps = 1e-6 * (run->period > 0.0 ? run->period : 1.0);
    double rate[2], b[2][NSW * NS], expo[NSW], jg[NS], fdummy[NS], trace;
    unsigned unused = 0u;
    for (int side = 0; side < 2; ++side) {
        const double sgn = side ? -1.0 : 1.0, ts = tc + sgn * eps;
        double ys[NS], fs[NS], grad[NSW * NS], dgdt[NSW];
        for (int r = 0; r < NS; ++r) ys[r] = y[r] + sgn * eps * f[r];
        model_rhs(ts, ys, st->s.w, st->mode, &unused, fs);
        model_switch_gradients(ts, ys, st->s.w, grad, dgdt);
        model_singular(ts, ys, st->s.w, b[side], expo);
        rate[side] = dgdt[i];
        for (int r = 0; r < NS; ++r) rate[side] += grad[(size_t)i * NS + r] * fs[r];
    }
    run->n_rhs += 2;
    const double curvature = (rate[0] - rate[1]) / (2.0 * eps);
    const double amp = copysign(pow(fabs(v), n), v);
    for (int r = 0; r < NS; ++r) {
        const double bdot = (b[0][(size_t)i * NS + r] - b[1][(size_t)i * NS + r]) / (2.0 * eps);
        S->gamma[j][r] = S->beta[j][r] * n * curvature / (2.0 * v) + amp * bdot;
    }
    model_rhs_jmul(tc, y, st->s.w, st->mode, &unused, 1, S->gamma[j], fdummy, jg, &trace);
    for (int r = 0; r < NS; ++r) S->jgamma[j][r] = jg[r];
}

static int add_singular_term(dop_state *st, hc_run *run, int i, double tc, const double *y, int approach)
{
    singular_t *S = &st->sing;
    double before[NS];
    singular_slope(st, before);
    int changed = 0;
    for (int j = S->n - 1; j >= 0; --j)
        if (S->sw[j] == i) remove_term(S, st->approach, j), changed = 1;
    double b[NSW * NS], expo[NSW], g[NSW], grad[NSW * NS], dgdt[NSW], f[NS], jb[NS], trace;
    unsigned unused = 0u;
    model_singular(tc, y, st->s.w, b, expo);
    if (!(expo[i] > 0.0)) {
        if (changed) carry_first_stage(st, before);
        return changed;
    }
    const double *bi = b + (size_t)i * NS;
    model_rhs_jmul(tc, y, st->s.w, st->mode, &unused, 1, bi, f, jb, &trace); /* f and J b_i */
    model_switches(tc, y, st->s.w, g);
    model_switch_gradients(tc, y, st->s.w, grad, dgdt);
    run->n_rhs++;
    double v = dgdt[i];
    for (int j = 0; j < NS; ++j) v += grad[(size_t)i * NS + j] * f[j];
    if (!(fabs(v) > 0.0) || !isfinite(v)) { /* grazing: no power law in tau */
        if (changed) carry_first_stage(st, before);
        return changed;
    }
    if (S->n == MAXSING) remove_term(S, st->approach, 0);
    const int j = S->n++;
    const double amp = copysign(pow(fabs(v), expo[i]), v);
    S->sw[j] = i, S->tc[j] = tc - g[i] / v, S->expo[j] = expo[i], S->quarters[j] = quarters_of(expo[i]);
    S->inv1[j] = 1.0 / (expo[i] + 1.0), S->inv2[j] = 1.0 / (expo[i] + 2.0), S->rate[j] = v;
    st->approach[j] = approach;
    for (int r = 0; r < NS; ++r) S->beta[j][r] = bi[r] * amp, S->jbeta[j][r] = jb[r] * amp;
    S->inv3[j] = 1.0 / (expo[i] + 3.0);
    next_order(st, run, j, y, f);
    carry_first_stage(st, before);
    return 1;
}

/* Drop the terms no longer worth their cost: an approach term whose target is gone or lies
 * more than SINGULAR_AHEAD steps ahead, and a departure term whose crossing lies more than
 * SINGULAR_REACH next steps behind (K[0] follows). Returns 1 if any was dropped. On the half-car, longer reaches did not save steps,
 * while every stage with a term costs two square roots more; so a departure term goes after
 * about one step. */
#define SINGULAR_REACH 0.5
/* An approach term whose crossing lies more than this many steps ahead is dropped: the steps
 * have shrunk for another reason (a stop engaging, say), the crossing its target predicted
 * may not come, and a power law centred on a crossing that does not come is itself a kink
 * in u (seen on the tumbling contact car: the steps collapsed to 1e-8 s behind such a term). */
#define SINGULAR_AHEAD 8.0
static int stale_term(const dop_state *st, int j)
{
    const singular_t *S = &st->sing;
    if (!st->approach[j]) return st->t - S->tc[j] > SINGULAR_REACH * st->h;
    const int target_gone = !(st->target < INFINITY && st->target_switch == S->sw[j]);
    return target_gone || S->tc[j] - st->t > SINGULAR_AHEAD * st->h;
}

static int prune_terms(dop_state *st)
{
    singular_t *S = &st->sing;
    int any = 0;
    for (int j = 0; j < S->n; ++j) any |= stale_term(st, j);
    if (!any) return 0;
    double before[NS];
    singular_slope(st, before);
    for (int j = S->n - 1; j >= 0; --j)
        if (stale_term(st, j)) remove_term(S, st->approach, j);
    carry_first_stage(st, before);
    return 1;
}

/* The first crossing inside the step (t, t + h) just computed: its switch (-1: none) and theta. */
static int first_crossing(dop_state *st, hc_run *run, const double *g1, unsigned seen, int landing, double *theta)
{
    double g0[NSW] = {0.0}; /* the switching functions at the step's start, once the interpolant is built */
    int first = -1;
    *theta = 2.0;
    for (int i = 0; i < MODEL_NSWITCH; ++i) {
        if (landing && i == st->target_switch) continue; /* this step ends on its crossing */
        const int expected = expected_side(i, st->mode, st->side);
        const int crossed = on_side(g1[i]) != expected;
        const int dip = !crossed && is_branch(i) && ((seen >> i) & 1u);
        if (!crossed && !dip) continue;
        if (!st->dense_ready) {
            method_dense(st, run, NS);
            model_switches(st->t, st->z, st->s.w, g0);
            st->dense_ready = 1;
        }
        double a, b, fa, fb, th = 0.0;
        const int found = bracket_crossing(&st->it, &st->s, i, expected, g0[i], g1[i], &a, &b, &fa, &fb);
        if (found == 0) continue; /* a stage strayed, the solution did not: no crossing */
        if (found == 1) {
            if (on_side(fa) != expected || fa == 0.0) fa = expected ? DBL_MIN : -DBL_MIN;
            th = locate(run, &st->it, &st->s, i, a, b, fa, fb);
        }
        if (th < *theta) {
            *theta = th;
            first = i;
        }
    }
    return first;
}

/* A step rejected by the error test that crossed a landing surface: the crossing, located on
 * its dense output, becomes the target of the next attempt (instead of shrinking the step
 * until a step short of the kink passes the error test). Returns 1 when a target is set. */
static int target_landing(dop_state *st, hc_run *run, const double *g1)
{
    double g0[NSW];
    int first = -1, ready = 0;
    double theta_first = 2.0;
    for (int i = 0; i < MODEL_NSWITCH; ++i) {
        if (!is_landing(i)) continue;
        const int expected = expected_side(i, st->mode, st->side);
        if (on_side(g1[i]) == expected) continue;
        if (!ready) {
            method_dense(st, run, NS);
            model_switches(st->t, st->z, st->s.w, g0);
            ready = 1;
        }
        double a, b, fa, fb;
        if (bracket_crossing(&st->it, &st->s, i, expected, g0[i], g1[i], &a, &b, &fa, &fb) != 1) continue;
        if (on_side(fa) != expected || fa == 0.0) fa = expected ? DBL_MIN : -DBL_MIN;
        const double theta = locate(run, &st->it, &st->s, i, a, b, fa, fb);
        if (theta < theta_first) {
            theta_first = theta;
            first = i;
        }
    }
    const double h_tiny = 64.0 * (nextafter(st->t, INFINITY) - st->t) + 1e-10 * st->h;
    if (first < 0 || theta_first * st->h <= h_tiny) return 0;
    st->target = st->t + theta_first * st->h;
    st->target_switch = first;
    st->h = st->target - st->t;
    run->n_events++;
    return 1;
}

/* Switch i's branch flips at (t, z): the mode bit, the saltation of the tangent vectors. */
static void flip_branch(dop_state *st, hc_run *run, int i)
{
    const unsigned before = st->mode;
    st->mode ^= 1u << i;
    st->side[i] = !st->side[i];
    apply_saltation(&st->s, run, i, st->t, st->z, before, st->mode);
}

static void restart_stage(dop_state *st, hc_run *run)
{
    step_variables(st);
    aug_rhs(&st->s, st->t, st->zs, st->mode, st->K[0]);
    run->n_rhs++;
}

/* The terms act on the state only: the tangent vectors' own non-smooth part at a crossing
 * (|D|^(n-1) in the Jacobian) is not subtracted, and the longer steps would integrate it
 * less accurately; so runs that carry tangent vectors keep the plain steps. (Measured with the
 * state's terms alone: on a period-1 orbit with spring crossings lambda_1 moved by 3e-4 1/s
 * and other exponents by up to 5e-3 1/s, alike at rtol 1e-7 and 1e-8.) */
static inline int subtracting(const hc_run *run)
{
    return MODEL_NSWITCH > 0 && run->subtract_singular && run->k == 0; /* no switch: no crossing to act at */
}

/* A landing target on switch i at t_target is set from the current step's interpolant: with
 * subtract_singular, the approach term of its spring. */
static void approach_target(dop_state *st, hc_run *run)
{
    if (!subtracting(run)) return;
    double y[NS];
    interp_eval(&st->it, st->target, y, NS);
    add_singular_term(st, run, st->target_switch, st->target, y, 1);
}

/* The step just landed on switch i at st->t: the approach term becomes the departure term, its
 * crossing time refined by a Newton step on g_i from the landed state (or, without one, a new
 * term from that state). */
static void depart_from(dop_state *st, hc_run *run, int i)
{
    if (!subtracting(run) || i < 0) return;
    singular_t *S = &st->sing;
    for (int j = 0; j < S->n; ++j) {
        if (S->sw[j] != i || !st->approach[j]) continue;
        double before[NS], g[NSW];
        singular_slope(st, before);
        model_switches(st->t, st->z, st->s.w, g);
        S->tc[j] = st->t - g[i] / S->rate[j];
        st->approach[j] = 0;
        carry_first_stage(st, before);
        return;
    }
    add_singular_term(st, run, i, st->t, st->z, 0);
}

/* The outcomes of handle_crossing: accept the step as it is; redo it (a branch flipped at its
 * start, or it must land on a crossing); it was cut at a branch crossing; the QR failed. */
enum { PROCEED = 0, REDO = 1, CUT = 2, FAILED = 3 };

/* What to do with a step that crossed switch `first` at theta: cut it there (a branch),
 * redo it to land on the crossing (a landing switch), or flip at its start. */
static int handle_crossing(dop_state *st, hc_run *run, int first, double theta, double factor, int *status)
{
    const double h_tiny = 64.0 * (nextafter(st->t, INFINITY) - st->t) + 1e-10 * st->h;
    const double t_event = st->t + theta * st->h;
    run->n_events++;
    if (theta * st->h <= h_tiny) { /* on the surface at the start of the step */
        if (!is_branch(first)) {
            st->side[first] = !st->side[first]; /* nothing to resolve */
            return PROCEED;
        }
        flip_branch(st, run, first);
        log_step(run, st->t, st->h, HC_STEP_FLIPPED, first);
        if (++st->flips_in_place > 8) {
            st->events = 0; /* give up freezing: the signs decide from here on */
            st->mode = HC_PHYSICAL;
            st->target = INFINITY;
            st->sing.n = 0;
        }
        restart_stage(st, run);
        return REDO;
    }
    if (is_landing(first)) { /* redo the step, ending on the crossing */
        st->target = t_event;
        st->target_switch = first;
        run->n_rejected++;
        log_step(run, st->t, st->h, HC_STEP_OVERSHOT, first);
        st->h = t_event - st->t;
        approach_target(st, run);
        return REDO;
    }
    /* A branch: the frozen branch is exact up to the crossing; cut the step there. */
    if (st->s.m > NS) method_dense(st, run, st->s.m);
    interp_eval(&st->it, t_event, st->znew, st->s.m);
    if (observers_pending(run, t_event)) observe(run, &st->it, t_event, st->znew);
    log_step(run, st->t, t_event - st->t, HC_STEP_CUT, first);
    memcpy(st->z, st->znew, sizeof(double) * st->s.m);
    st->t = t_event;
    flip_branch(st, run, first);
    st->flips_in_place = 0;
    run->n_accepted++;
    if (maybe_orthonormalise(run, st->z, st->t, 0, &st->qr_index) == 0) {
        *status = HC_NONFINITE;
        return FAILED;
    }
    restart_stage(st, run);
    st->h = fmin(st->h * factor, st->h);
    if (run->restart_after_cut) {
        /* The new branch may need a much shorter step than the old one (a travel stop engaging at
         * speed): start it with the starting-step estimate from its own vector field. */
        double f0[NS];
        state_slope(st, f0);
        const double h_new = initial_step(&st->s, st->t, st->z, f0, st->h, run->rtol, run->atol, st->mode,
                                          error_exponent(st->method));
        run->n_rhs++;
        st->h = fmin(st->h, h_new);
    }
    return CUT;
}

/* The step that just landed on its target crossing: the switch changes side (and branch).
 * A landing-only switch (a spring) changes side at once: its force is one expression on both
 * sides, so a landing a little short of the crossing only moves the bookkeeping. A branch
 * switch's expression changes (a tyre's contact force), so it flips only if it did cross: a
 * target located on the dense output of a long rejected step can fall short, and then one
 * Newton step on g along the flow (dg/dt = grad g . f + g_t, f the first-same-as-last stage)
 * gives the remaining time, where the next step lands. */
static int finish_landing(dop_state *st, hc_run *run, double h_last)
{
    const int i = st->target_switch;
    st->target = INFINITY;
    st->target_switch = -1;
    if (i < 0 || i >= MODEL_NSWITCH) return 0;
    if (!is_branch(i)) {
        st->side[i] = !st->side[i];
        return 0;
    }
    double g[NSW];
    model_switches(st->t, st->z, st->s.w, g);
    if (g[i] != 0.0 && on_side(g[i]) == expected_side(i, st->mode, st->side)) {
        double grad[NSW * NS], dgdt[NSW];
        model_switch_gradients(st->t, st->z, st->s.w, grad, dgdt);
        double rate = dgdt[i];
        double f[NS];
        state_slope(st, f);
        for (int j = 0; j < NS; ++j) rate += grad[(size_t)i * NS + j] * f[j];
        const double remaining = -g[i] / rate;
        const double h_tiny = 64.0 * (nextafter(st->t, INFINITY) - st->t) + 1e-10 * h_last;
        if (remaining > h_tiny) { /* short of the surface: land again (else within rounding of it) */
            if (remaining < h_last) {
                st->target = st->t + remaining;
                st->target_switch = i;
            }
            return 0;
        }
    }
    flip_branch(st, run, i);
    return 1; /* the branch changed: the first-same-as-last stage is stale */
}

/* The state at t0: z from y, each switch's side and the frozen branches, the first stage, the
 * first step (run->h, or the starting-step estimate). */
static void start_state(dop_state *st, hc_run *run, const double *w, unsigned *mismatch, double t0, const double *y,
                        double t_end)
{
    st->method = run->method;
    st->s = (system_t){w, run->k, NS + NS * run->k + (run->k > 0), mismatch, NULL};
    st->events = run->events && MODEL_NSWITCH > 0;
    st->flips_in_place = 0;
    st->tangent_err = 0.0;
    st->tangent_binding = 0;
    st->qr_index = run->k > 0 ? (long)floor((t0 - run->qr_t0) / run->qr_dt + 1e-9) : 0;
    st->mode = HC_PHYSICAL;
    st->target = INFINITY;
    st->target_switch = -1;
    st->sing.n = 0;
    st->s.sing = &st->sing;
    for (int i = 0; i < NSW; ++i) st->side[i] = 0;
    load_z(run, y, st->z);
    if (st->events) {
        double g[NSW];
        model_switches(t0, st->z, w, g);
        st->mode = 0u;
        for (int i = 0; i < MODEL_NSWITCH; ++i) {
            st->side[i] = on_side(g[i]);
            if (is_branch(i) && st->side[i]) st->mode |= 1u << i;
        }
    }
    st->t = t0;
    restart_stage(st, run);
    st->h = run->h > 0.0 ? run->h
                         : initial_step(&st->s, t0, st->z, st->K[0], t_end - t0, run->rtol, run->atol, st->mode,
                                        error_exponent(run->method));
}

/* ------------------------------------------------------------- signals ------ */

/* run->stop_on_signal: while the run lasts, a handler of our own stands in for each of SIGINT
 * and SIGTERM it names (bits 0 and 1) whose handler is a function (Python's, which marks the signal pending: the
 * interpreter runs its Python handler once the call returns). Ours notes the signal for the
 * loops and calls the handler it replaced, so the process sees the signal as before, only
 * sooner: the run ends at its next step with HC_SIGNALLED, at the state it reached, instead of
 * integrating on to t_end. A signal ignored or left at its default action is left alone (pool
 * workers ignore SIGINT). Compiled only into the engine's extension (HC_WATCH_SIGNALS, where
 * Python.h has enabled POSIX): an FMU leaves its host's signals alone. */
#if defined(HC_WATCH_SIGNALS) && !defined(_WIN32)
#include <errno.h>
#include <signal.h>

#define HC_NWATCHED 2
static const int hc_watched[HC_NWATCHED] = {SIGINT, SIGTERM};
static struct sigaction hc_replaced[HC_NWATCHED];
static int hc_installed[HC_NWATCHED];
static volatile sig_atomic_t hc_signal_seen;

static void hc_on_signal(int sig, siginfo_t *info, void *context)
{
    const int saved_errno = errno;
    hc_signal_seen = 1;
    for (int i = 0; i < HC_NWATCHED; ++i) {
        if (hc_watched[i] != sig) continue;
        const struct sigaction *old = &hc_replaced[i];
        if (old->sa_flags & SA_SIGINFO)
            old->sa_sigaction(sig, info, context);
        else
            old->sa_handler(sig);
    }
    errno = saved_errno;
}

static void watch_signals(const hc_run *run)
{
    if (!run->stop_on_signal) return; /* (another thread's run may be watching) */
    hc_signal_seen = 0;
    for (int i = 0; i < HC_NWATCHED; ++i) {
        struct sigaction old;
        hc_installed[i] = 0;
        if (!((run->stop_on_signal >> i) & 1) || sigaction(hc_watched[i], NULL, &old) != 0) continue;
        const int is_function = (old.sa_flags & SA_SIGINFO) || (old.sa_handler != SIG_DFL && old.sa_handler != SIG_IGN);
        /* ours already (a process forked during a watched run): chaining to it would recurse */
        const int is_ours = (old.sa_flags & SA_SIGINFO) && old.sa_sigaction == hc_on_signal;
        if (!is_function || is_ours) continue;
        struct sigaction ours;
        memset(&ours, 0, sizeof ours);
        ours.sa_sigaction = hc_on_signal;
        ours.sa_mask = old.sa_mask;
        ours.sa_flags = (old.sa_flags | SA_SIGINFO) & ~SA_RESETHAND;
        hc_replaced[i] = old;
        hc_installed[i] = sigaction(hc_watched[i], &ours, NULL) == 0;
    }
}

static void unwatch_signals(void)
{
    for (int i = 0; i < HC_NWATCHED; ++i)
        if (hc_installed[i]) sigaction(hc_watched[i], &hc_replaced[i], NULL), hc_installed[i] = 0;
}

static inline int signalled(const hc_run *run) { return run->stop_on_signal && hc_signal_seen; }
#else
static void watch_signals(const hc_run *run) { (void)run; }
static void unwatch_signals(void) {}
static inline int signalled(const hc_run *run) { (void)run; return 0; }
#endif

/* The step budgets: all attempted steps (max_steps), and those within one forcing period
 * (max_steps_per_period, counted from the first step at or after window->end). */
typedef struct {
    double end;
    long steps;
} step_window;

static int within_budget(const dop_state *st, const hc_run *run, step_window *window)
{
    const long attempted = run->n_accepted + run->n_rejected;
    if (run->max_steps > 0 && attempted >= run->max_steps) return HC_MAX_STEPS;
    if (run->max_steps_per_period > 0) {
        if (st->t >= window->end) {
            window->end = st->t + run->period;
            window->steps = attempted;
        }
        if (attempted - window->steps > run->max_steps_per_period) return HC_STEP_RATE;
    }
    return HC_OK;
}

/* Take the step that passed the error test and ended at t_new (no crossing inside it, or it
 * landed on its target): count and log it, feed the observers, move z and the first stage on,
 * finish a landing, then check the bound and re-orthonormalise the tangent vectors when due. */
static int accept_step(dop_state *st, hc_run *run, double t_start, double t_new, int landing, int last)
{
    const int m = st->s.m;
    run->n_accepted++;
    log_step(run, st->t, t_new - st->t, landing ? HC_STEP_LANDED : HC_STEP_ACCEPTED, landing ? st->target_switch : -1);
    if (observers_pending(run, t_new)) {
        if (!st->dense_ready) method_dense(st, run, NS);
        observe(run, &st->it, t_new, st->znew);
    }
    memcpy(st->z, st->znew, sizeof(double) * m);
    memcpy(st->K[0], st->K[fsal_stage(st)], sizeof(double) * m);
    st->t = t_new;
    int stale_fsal = 0;
    if (landing) {
        const int i = st->target_switch;
        stale_fsal = finish_landing(st, run, t_new - t_start);
        depart_from(st, run, i);
    }
    if (!within_bound(run, st->z)) return HC_BEYOND_BOUND;
    const int qr = maybe_orthonormalise(run, st->z, st->t, last, &st->qr_index);
    if (qr == 0) return HC_NONFINITE;
    if ((qr == 2 || stale_fsal) && !last) restart_stage(st, run);
    return HC_OK;
}

/* DOP853 or Tsit5 (run->method), adaptive, with the switching surfaces and the singular terms.
 * The step size follows an I controller, as Hairer's DOP853 does (its PI parameter beta = 0).
 * Measured with DOP853 on the half-car's 400 s run (rtol 1e-7 and 1e-8, with and without the singular
 * terms): a PI controller (h *= safety err^-(1/8 - w beta) err_prev^beta, beta 0.04-0.05, w 0.2
 * or 0.75) rejected 19-47 % fewer steps but accepted more, for 1-20 % more RHS evaluations
 * (beta 0.08 made the rtol 1e-13 reference run collapse); safety 0.85-0.95 and max_factor 3-10
 * moved the evaluations by under 4 %. */
static int integrate_adaptive(hc_run *run, const double *w, double t0, double *y, double t_end)
{
    const double safety = 0.9, min_factor = 0.2, max_factor = 10.0;
    const double expo = error_exponent(run->method);
    unsigned mismatch = 0u;
    dop_state st_;
    dop_state *st = &st_;
    start_state(st, run, w, &mismatch, t0, y, t_end);
    double g1[NSW];
    int rejected_last = 0, status = HC_OK, nonfinite_trial = 0;
    step_window window = {t0 + run->period, 0};
    observe(run, NULL, t0, st->z);

    while (st->t < t_end) {
        status = signalled(run) ? HC_SIGNALLED : within_budget(st, run, &window);
        if (status != HC_OK) break;
        const double h_min = 10.0 * (nextafter(st->t, INFINITY) - st->t);
        if (st->target < INFINITY && st->target - st->t <= h_min) {
            /* A cut at another surface (e.g. an undamped tyre's clamp, which coincides with its
             * touch-down) has already brought the step to its landing target. */
            const int i = st->target_switch;
            const int flipped = finish_landing(st, run, st->h);
            depart_from(st, run, i);
            if (flipped) restart_stage(st, run);
            continue;
        }
        if (run->h_max > 0.0 && st->h > run->h_max) st->h = run->h_max;
        if (st->sing.n > 0) prune_terms(st);
        if (st->h < h_min) {
            status = nonfinite_trial ? HC_NONFINITE : HC_STEP_COLLAPSE;
            break;
        }
        int last = 0, landing = 0;
        if (st->target < INFINITY && st->t + st->h >= st->target - h_min) {
            st->h = st->target - st->t;
            landing = 1;
        }
        if (st->t + st->h >= t_end - h_min) {
            st->h = t_end - st->t;
            last = 1;
        }
        mismatch = 0u;
        const double t_start = st->t;
        const double t_new = last ? t_end : (landing ? st->target : st->t + st->h);
        step_variables(st);
        method_stages(st, run, t_new);
        step_end_state(st, t_new);
        const unsigned seen = mismatch;
        const double err = method_error(st, run);
        if (!isfinite(err) || !state_finite(st->znew)) {
            /* Retry with a much smaller step; if that cannot help, report the non-finite state. */
            nonfinite_trial = 1;
            run->n_rejected++;
            log_step(run, st->t, st->h, HC_STEP_REJECTED, -1);
            st->h *= min_factor;
            rejected_last = 1;
            continue;
        }
        if (err > 1.0) {
            run->n_rejected++;
            log_step(run, st->t, st->h, HC_STEP_REJECTED, -1);
            rejected_last = 1;
            if (st->events && run->land_on_rejection && !landing) {
                model_switches(t_new, st->znew, w, g1);
                if (target_landing(st, run, g1)) {
                    approach_target(st, run);
                    continue;
                }
            }
            st->h *= fmax(min_factor, safety * pow(err, -expo));
            continue;
        }
        nonfinite_trial = 0;
        const double sized = sizing_error(st, err);
        double factor = sized == 0.0 ? max_factor : fmin(max_factor, safety * pow(sized, -expo));
        if (rejected_last) factor = fmin(1.0, factor);
        st->dense_ready = 0;
        if (st->events) {
            model_switches(t_new, st->znew, w, g1);
            double theta;
            const int first = first_crossing(st, run, g1, seen, landing, &theta);
            if (first >= 0) {
                const int what = handle_crossing(st, run, first, theta, factor, &status);
                if (what == FAILED) break;
                if (what == CUT) rejected_last = 0;
                if (what != PROCEED) continue;
            }
        }
        st->flips_in_place = 0;
        status = accept_step(st, run, t_start, t_new, landing, last);
        if (status != HC_OK) break;
        rejected_last = 0;
        st->h *= factor;
        if (run->repeated) break;
    }
    run->h = st->h;
    run->t = st->t;
    unpack(run, st->z, y);
    return status;
}

/* ------------------------------------------------------------------- RK4 ------ */

static int integrate_rk4(hc_run *run, const double *w, double t0, double *y, double t_end)
{
    unsigned mismatch = 0u;
    const system_t s = {w, run->k, NS + NS * run->k + (run->k > 0), &mismatch};
    const int m = s.m;
    const double h = run->h;
    const unsigned mode = HC_PHYSICAL;
    double z[ZMAX], ztmp[ZMAX], znew[ZMAX], k1[ZMAX], k2[ZMAX], k3[ZMAX], k4[ZMAX], fnew[ZMAX];
    long qr_index = run->k > 0 ? (long)floor((t0 - run->qr_t0) / run->qr_dt + 1e-9) : 0;
    interp_t it;
    int status = HC_OK;

    load_z(run, y, z);
    /* Steps of exactly h from t0 (times t0 + i h, no accumulated rounding); the last one ends at t_end. */
    long n_steps = (long)ceil((t_end - t0) / h - 1e-9);
    if (n_steps < 1) n_steps = 1;
    aug_rhs(&s, t0, z, mode, k1);
    run->n_rhs++;
    observe(run, NULL, t0, z);
    double t = t0;
    for (long step = 0; step < n_steps; ++step) {
        if (run->max_steps > 0 && run->n_accepted >= run->max_steps) {
            status = HC_MAX_STEPS;
            break;
        }
        if (signalled(run)) {
            status = HC_SIGNALLED;
            break;
        }
        const double t_new = (step == n_steps - 1) ? t_end : t0 + (double)(step + 1) * h;
        const double hh = t_new - t;
        for (int i = 0; i < m; ++i) ztmp[i] = z[i] + 0.5 * hh * k1[i];
        aug_rhs(&s, t + 0.5 * hh, ztmp, mode, k2);
        for (int i = 0; i < m; ++i) ztmp[i] = z[i] + 0.5 * hh * k2[i];
        aug_rhs(&s, t + 0.5 * hh, ztmp, mode, k3);
        for (int i = 0; i < m; ++i) ztmp[i] = z[i] + hh * k3[i];
        aug_rhs(&s, t_new, ztmp, mode, k4);
        for (int i = 0; i < m; ++i) znew[i] = z[i] + hh / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        if (!state_finite(znew)) {
            status = HC_NONFINITE;
            break;
        }
        aug_rhs(&s, t_new, znew, mode, fnew);
        run->n_rhs += 4;
        run->n_accepted++;
        if (observers_pending(run, t_new)) {
            it.kind = INTERP_HERMITE;
            it.sing = NULL;
            it.t_old = t;
            it.h = hh;
            it.y_old = z;
            it.y_new = znew;
            it.f_old = k1;
            it.f_new = fnew;
            observe(run, &it, t_new, znew);
        }
        memcpy(z, znew, sizeof(double) * m);
        memcpy(k1, fnew, sizeof(double) * m);
        t = t_new;
        if (!within_bound(run, z)) {
            status = HC_BEYOND_BOUND;
            break;
        }
        const int last = step == n_steps - 1;
        const int qr = maybe_orthonormalise(run, z, t, last, &qr_index);
        if (qr == 0) {
            status = HC_NONFINITE;
            break;
        }
        if (qr == 2 && !last) {
            aug_rhs(&s, t, z, mode, k1);
            run->n_rhs++;
        }
        if (run->repeated) break;
    }
    run->t = t;
    unpack(run, z, y);
    return status;
}

int hc_integrate(hc_run *run, const double *w, double t0, double *y, double t_end)
{
    run->t = t0;
    if (!check_input(run, t0, t_end)) return HC_BAD_INPUT;
    if (!state_finite(y)) return HC_NONFINITE;
    watch_signals(run);
    const int status = run->method == HC_RK4 ? integrate_rk4(run, w, t0, y, t_end)
                                             : integrate_adaptive(run, w, t0, y, t_end);
    unwatch_signals();
    return status;
}
