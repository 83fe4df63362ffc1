/* Public interface of the simulation core (declared to cffi by analysis/engine/native.py).
 *
 * One extension module per model: the generated model source (model_prepare,
 * model_rhs, model_jac, model_rhs_jmul, model_switches, model_derived, MODEL_NSTATE...)
 * and this core are compiled as one translation unit, so the integrators inline the
 * model and the integration loop never returns to Python.
 */
#ifndef HC_INTEGRATE_H
#define HC_INTEGRATE_H

enum hc_method { HC_DOP853 = 0, HC_RK4 = 1, HC_TSIT5 = 2 };

enum hc_status {
    HC_OK = 0,
    HC_NONFINITE = 1,      /* the state (or the error estimate) stopped being finite */
    HC_STEP_COLLAPSE = 2,  /* the adaptive step fell below 10 ulp of t */
    HC_MAX_STEPS = 3,      /* the step budget ran out */
    HC_BAD_INPUT = 4,      /* an argument is out of range (checked again in Python) */
    HC_BEYOND_BOUND = 5,   /* a state component left [-state_bound, state_bound]: the motion diverges */
    HC_STEP_RATE = 6,      /* more than max_steps_per_period attempted steps within one forcing period */
    HC_SIGNALLED = 7       /* stop_on_signal: a watched signal reached the process during the run */
};

/* What each entry of the step log records (run->step_log, 4 doubles: t, h, what, switch). */
enum hc_step_kind {
    HC_STEP_ACCEPTED = 0,   /* a step accepted by the error test */
    HC_STEP_REJECTED = 1,   /* rejected by the error test (or a non-finite trial) */
    HC_STEP_OVERSHOT = 2,   /* accepted by the error test, then redone to end on a landing surface */
    HC_STEP_CUT = 3,        /* accepted up to a branch surface inside it (the step is cut there) */
    HC_STEP_LANDED = 4,     /* accepted, ending on a landing surface */
    HC_STEP_FLIPPED = 5     /* no progress: a branch flipped at the start of the step, which is redone */
};

typedef struct {
    /* --- method and error control --------------------------------------------- */
    int method;            /* enum hc_method */
    double rtol, atol;     /* DOP853, Tsit5: mixed error test on the state components only */
    double h;              /* in: first step (adaptive, 0 = automatic) or the step (RK4); out: last step */
    double h_max;          /* adaptive step limit (0 = none) */
    long max_steps;        /* budget of attempted steps (0 = none) */
    int events;            /* DOP853, Tsit5: 1 = locate the model's switching surfaces and end or cut
                              steps on them; 0 = step through them */
    int land_on_rejection; /* adaptive with events: a step rejected by the error test that crossed a
                              landing surface is redone to end on the crossing (1) or shrunk (0) */
    int restart_after_cut; /* adaptive with events: after a cut at a branch surface, bound the next step
                              by the starting-step estimate on the new branch (1) or not (0) */
    int roots_to_resolution; /* adaptive with events: locate a crossing to the resolution of t, 8 ulp
                                of the step's end time (1), or to 1e-14 of the step (0) */
    int subtract_singular; /* adaptive with events: near a spring's zero crossing, integrate
                              u = y - Pi(t), the solution less the part its sgn(D)|D|^n drives (1),
                              or y itself (0; the default) */

    int stop_on_signal;    /* bit 0 SIGINT, bit 1 SIGTERM: while the run lasts, that signal, where the
                              process handles it (the handler in place is a function: Python's), also
                              ends the run at its next step with HC_SIGNALLED, the handler having run
                              as well; 0: a signal waits for the run to return (in an FMU always) */

    /* --- divergence guards ------------------------------------------------------ */
    double state_bound;    /* |y_i| beyond it is a divergence (0 = no bound) */
    double period;         /* the forcing period, the window of the step-rate guard */
    long max_steps_per_period; /* attempted steps allowed within one period (0 = no limit) */

    /* --- samples on a uniform grid t_i = sample_t0 + i sample_dt, i < sample_n ---- */
    double sample_t0, sample_dt;
    long sample_n;
    double *samples;       /* sample_n x NSTATE, row-major, allocated by the caller */
    long n_samples;        /* in/out: rows written so far (a continued run appends) */
    int repeat_max;        /* > 0: end the run at the first accepted step end at or after the sample
                              with which the samples first repeat with a period m <= repeat_max:
                              the last m rows equal the m before them to repeat_tol times (each
                              state's largest |value| over the last 2 repeat_max + 1 rows, plus
                              atol); 0 = never */
    double repeat_tol;
    int repeated;          /* out: that period m (the run ended there, at t <= t_end), or 0 */

    /* --- running max |y_j| over the grid t_i = max_t0 + i max_dt, i < max_n ------ */
    double max_t0, max_dt;
    long max_n;
    long n_max_points;     /* in/out: grid points visited so far */
    double *maxabs;        /* NSTATE, in/out */

    /* --- variational equations Phi' = J Phi for k tangent vectors ---------------- */
    int k;                 /* 0 = no tangent vectors */
    double *phi;           /* NSTATE x k, row-major, in/out */
    double qr_t0, qr_dt;   /* re-orthonormalise at the first step end after qr_t0 + m qr_dt;
                              qr_dt = INFINITY never does, leaving Phi the fundamental matrix */
    double *log_r;         /* k accumulated log|R_jj|, in/out */
    double tangent_tol;    /* > 0: a step whose error estimate of a tangent vector exceeds tangent_tol
                              times that vector's norm is rejected, and the tangent's error sizes the
                              steps after it while it stays the larger; 0 = the state's test alone */
    double trace_integral; /* in/out: integral of trace J dt along the orbit (+ log|det S| at jumps) */
    double *history;       /* history_cap x (1 + k): t and log_r after each QR */
    long history_cap;
    long n_history;        /* in/out */

    /* --- diagnostics: every attempted step (t, h, enum hc_step_kind, switch or -1) -- */
    double *step_log;      /* step_log_cap x 4, or NULL */
    long step_log_cap;
    long n_step_log;       /* out: entries written (at most step_log_cap) */

    /* --- outcome -------------------------------------------------------------- */
    double t;              /* time reached (the failure time when status != HC_OK) */
    long n_accepted, n_rejected, n_rhs, n_events, n_jumps;
    long n_tangent_rejected; /* out: of the rejected steps, those the tangent vectors' test rejected */
} hc_run;

int hc_nstate(void);
int hc_nparam(void);
int hc_nwork(void);
int hc_nderived(void);
int hc_nswitch(void);
int hc_noutput(void);
void hc_prepare(const double *p, double *w);
void hc_rhs(double t, const double *y, const double *w, double *dy);
void hc_jac(double t, const double *y, const double *w, double *jac);
void hc_rhs_jmul(double t, const double *y, const double *w, int k, const double *phi,
                 double *dy, double *dphi, double *trace);
void hc_switches(double t, const double *y, const double *w, double *g);
void hc_switch_gradients(double t, const double *y, const double *w, double *grad, double *dgdt);
/* Each switch's leading non-smooth term f = ... + b_i spow(g_i, n_i): b[i*N + j], n[i] (0: none). */
void hc_singular(double t, const double *y, const double *w, double *b, double *n);
void hc_derived(const double *p, double *out);
void hc_outputs(double t, const double *y, const double *w, double *out);
/* The outputs at n samples: t[n], y[n x NSTATE] -> out[n x NOUTPUT] (row-major). */
void hc_outputs_many(long n, const double *t, const double *y, const double *w, double *out);
/* Integrate from (t0, y) to t_end; y is overwritten with the final (or last good) state. */
int hc_integrate(hc_run *run, const double *w, double t0, double *y, double t_end);

#endif
