/* FMI 2.0 Model Exchange and Co-Simulation around one generated model.
 *
 * One translation unit: fmu_model.h (written at export time by analysis/fmu/export.py)
 * includes the model's generated C and holds its tables (start values, allowed ranges,
 * names); integrate.c (the engine's simulation core) supplies hc_integrate for fmi2DoStep.
 * The generated functions are static, so they inline here exactly as in the engine's
 * extension module.
 *
 * Value references (fixed by fmu_model.h, mirrored in modelDescription.xml):
 *   FMU_VR_PARAMS + i   parameter i (the order of model_prepare's p)
 *   FMU_VR_STATES + i   state y[i]
 *   FMU_VR_DERIVS + i   its derivative f_i(t, y)
 *   FMU_VR_OUTPUTS + i  element output i (model_outputs)
 *   FMU_VR_TIME         the independent variable
 *
 * Model Exchange: the right-hand side is evaluated with mode = HC_PHYSICAL, so the sign
 * of each damper's relative velocity picks its branch; the vector field is continuous,
 * there are no discrete states and no time events, so the event-mode functions only
 * change the phase. Co-Simulation: fmi2DoStep integrates with the engine's DOP853 with
 * the switching surfaces located (the engine's default), rtol = the experiment's
 * tolerance, atol = rtol / 100 (the ratio of the engine's defaults 1e-8 and 1e-10).
 */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmi2.h"
#include "fmu_model.h"
#include "integrate.c"

#if FMU_NPARAM != MODEL_NPARAM || FMU_NSTATE != MODEL_NSTATE || FMU_NOUTPUT != MODEL_NOUTPUT
#error "fmu_model.h was written for another model than the one it includes"
#endif

#define FMU_NP MODEL_NPARAM
#define FMU_NS MODEL_NSTATE
#define FMU_NO (MODEL_NOUTPUT > 0 ? MODEL_NOUTPUT : 1)
#define FMU_NP1 (MODEL_NPARAM > 0 ? MODEL_NPARAM : 1)
#define FMU_NVR (FMU_VR_TIME + 1)
#define FMU_DEFAULT_RTOL 1e-8
#define FMU_ATOL_PER_RTOL 1e-2
#define FMU_STEPS_PER_PERIOD 200000.0 /* the engine's step budget (analysis/engine/integrate.py) */

enum fmu_phase { PH_INSTANTIATED, PH_INIT, PH_EVENT, PH_CONTINUOUS, PH_STEP, PH_TERMINATED };

/* What an FMU state saves and restores. */
typedef struct {
    double t;
    double p[FMU_NP1];
    double w[MODEL_NWORK];
    double y[FMU_NS];
    double h_next; /* Co-Simulation: DOP853's proposed next step, carried from one fmi2DoStep to the next */
    double rtol, atol;
    int phase;
} fmu_dynamic;

typedef struct {
    fmu_dynamic d;
    fmi2Type type;
    fmi2CallbackLogger logger;
    fmi2CallbackAllocateMemory allocate;
    fmi2CallbackFreeMemory release;
    fmi2ComponentEnvironment environment;
    char name[128];
} fmu_instance;

static const char *const FMU_PHASE_NAMES[] = {
    "instantiated", "initialization mode", "event mode", "continuous-time mode", "step complete", "terminated"};

static void fmu_log(const fmu_instance *m, fmi2Status status, const char *fmt, ...)
{
    if (m == NULL || m->logger == NULL) return;
    char message[1024];
    va_list args;
    va_start(args, fmt);
    vsnprintf(message, sizeof message, fmt, args);
    va_end(args);
    m->logger(m->environment, m->name, status, status >= fmi2Error ? "logStatusError" : "logStatusWarning", "%s",
              message);
}

#define FMU_REQUIRE(cond, ...)                    \
    do {                                          \
        if (!(cond)) {                            \
            fmu_log(m, fmi2Error, __VA_ARGS__);   \
            return fmi2Error;                     \
        }                                         \
    } while (0)

#define FMU_INSTANCE(c)                            \
    fmu_instance *m = (fmu_instance *)(c);         \
    if (m == NULL) return fmi2Error

static void fmu_describe_state(const double *y, char *out, size_t size)
{
    size_t used = 0;
    out[0] = '\0';
    for (int i = 0; i < FMU_NS && used + 1 < size; ++i) {
        int n = snprintf(out + used, size - used, "%s%s = %.6g", i ? ", " : "", FMU_STATE_NAMES[i], y[i]);
        if (n < 0) break;
        used += (size_t)n;
    }
}

static int fmu_all_finite(const double *v, int n)
{
    for (int i = 0; i < n; ++i)
        if (!isfinite(v[i])) return 0;
    return 1;
}

/* Whether value is in parameter i's allowed range (FMU_ALLOWED[i] says it in words). */
static int fmu_param_admits(int i, double value)
{
    if (!isfinite(value)) return 0;
    if (value < FMU_LOWER[i] || (value == FMU_LOWER[i] && !FMU_LOWER_INCLUSIVE[i])) return 0;
    if (value > FMU_UPPER[i] || (value == FMU_UPPER[i] && !FMU_UPPER_INCLUSIVE[i])) return 0;
    return 1;
}

static void fmu_start_values(fmu_dynamic *d)
{
    d->t = 0.0;
    for (int i = 0; i < FMU_NP; ++i) d->p[i] = FMU_START[i];
    for (int i = 0; i < FMU_NS; ++i) d->y[i] = 0.0; /* the static equilibrium, as analysis.simulate starts */
    model_prepare(d->p, d->w);
    d->h_next = 0.0;
    d->rtol = FMU_DEFAULT_RTOL;
    d->atol = FMU_DEFAULT_RTOL * FMU_ATOL_PER_RTOL;
    d->phase = PH_INSTANTIATED;
}

/* The derivatives at (t, y): 0 and a logged error when they are not finite. */
static int fmu_derivatives(const fmu_instance *m, double t, const double *y, const double *w, double *dy)
{
    unsigned unused = 0u;
    model_rhs(t, y, w, HC_PHYSICAL, &unused, dy);
    if (fmu_all_finite(dy, FMU_NS)) return 1;
    char state[512];
    fmu_describe_state(y, state, sizeof state);
    fmu_log(m, fmi2Error, "the derivatives are not finite at t = %.9g s, state %s", t, state);
    return 0;
}

/* Every variable's value at (t, y, w) by value reference; derivatives and outputs only when asked. */
static int fmu_values(const fmu_instance *m, double t, const double *y, const double *w, int derivatives,
                      int outputs, double *values)
{
    for (int i = 0; i < FMU_NP; ++i) values[FMU_VR_PARAMS + (unsigned)i] = w[i]; /* w starts with p */
    for (int i = 0; i < FMU_NS; ++i) values[FMU_VR_STATES + (unsigned)i] = y[i];
    if (derivatives && !fmu_derivatives(m, t, y, w, values + FMU_VR_DERIVS)) return 0;
    if (outputs && MODEL_NOUTPUT > 0) model_outputs(t, y, w, values + FMU_VR_OUTPUTS);
    values[FMU_VR_TIME] = t;
    return 1;
}

static int fmu_is_param(fmi2ValueReference vr) { return vr < FMU_VR_PARAMS + FMU_NP; }
static int fmu_is_state(fmi2ValueReference vr) { return vr >= FMU_VR_STATES && vr < FMU_VR_STATES + FMU_NS; }
static int fmu_is_deriv(fmi2ValueReference vr) { return vr >= FMU_VR_DERIVS && vr < FMU_VR_DERIVS + FMU_NS; }
static int fmu_is_output(fmi2ValueReference vr)
{
    return vr >= FMU_VR_OUTPUTS && vr < FMU_VR_OUTPUTS + MODEL_NOUTPUT;
}

/* ---------------------------------------------------------------- common ------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return "2.0"; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[])
{
    /* Errors and warnings are always logged; there is no debug output to switch on. */
    (void)loggingOn;
    (void)nCategories;
    (void)categories;
    return c == NULL ? fmi2Error : fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    (void)loggingOn;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    fmu_instance probe;
    memset(&probe, 0, sizeof probe);
    probe.logger = functions->logger;
    probe.environment = functions->componentEnvironment;
    snprintf(probe.name, sizeof probe.name, "%s", instanceName ? instanceName : FMU_MODEL_IDENTIFIER);
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) {
        fmu_log(&probe, fmi2Error, "GUID %s does not match this FMU's %s", fmuGUID ? fmuGUID : "(none)", FMU_GUID);
        return NULL;
    }
    if (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation) {
        fmu_log(&probe, fmi2Error, "unknown fmuType %d", (int)fmuType);
        return NULL;
    }
    fmu_instance *m = (fmu_instance *)functions->allocateMemory(1, sizeof(fmu_instance));
    if (m == NULL) {
        fmu_log(&probe, fmi2Error, "out of memory");
        return NULL;
    }
    *m = probe;
    m->type = fmuType;
    m->allocate = functions->allocateMemory;
    m->release = functions->freeMemory;
    fmu_start_values(&m->d);
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    fmu_instance *m = (fmu_instance *)c;
    if (m != NULL) m->release(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    FMU_INSTANCE(c);
    (void)stopTimeDefined;
    (void)stopTime;
    FMU_REQUIRE(m->d.phase == PH_INSTANTIATED, "fmi2SetupExperiment must come before initialization");
    FMU_REQUIRE(isfinite(startTime), "startTime = %g must be finite", startTime);
    if (toleranceDefined) {
        FMU_REQUIRE(isfinite(tolerance) && tolerance >= 1e-15 && tolerance < 1.0,
                    "tolerance = %g must be in [1e-15, 1)", tolerance);
        m->d.rtol = tolerance;
        m->d.atol = tolerance * FMU_ATOL_PER_RTOL;
    }
    m->d.t = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    FMU_INSTANCE(c);
    FMU_REQUIRE(m->d.phase == PH_INSTANTIATED, "fmi2EnterInitializationMode in %s", FMU_PHASE_NAMES[m->d.phase]);
    m->d.phase = PH_INIT;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    FMU_INSTANCE(c);
    FMU_REQUIRE(m->d.phase == PH_INIT, "fmi2ExitInitializationMode in %s", FMU_PHASE_NAMES[m->d.phase]);
    m->d.phase = m->type == fmi2ModelExchange ? PH_EVENT : PH_STEP;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    FMU_INSTANCE(c);
    m->d.phase = PH_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    FMU_INSTANCE(c);
    fmu_start_values(&m->d);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[])
{
    FMU_INSTANCE(c);
    int derivatives = 0, outputs = 0;
    for (size_t k = 0; k < nvr; ++k) {
        FMU_REQUIRE(vr[k] < FMU_NVR, "fmi2GetReal: no Real variable has value reference %u", vr[k]);
        derivatives |= fmu_is_deriv(vr[k]);
        outputs |= fmu_is_output(vr[k]);
    }
    double values[FMU_NVR];
    if (!fmu_values(m, m->d.t, m->d.y, m->d.w, derivatives, outputs, values)) return fmi2Error;
    for (size_t k = 0; k < nvr; ++k) value[k] = values[vr[k]];
    return fmi2OK;
}

static fmi2Status fmu_set_parameter(fmu_instance *m, int i, double value)
{
    const int phase = m->d.phase;
    const int tunable_now = (m->type == fmi2ModelExchange && phase == PH_EVENT) || phase == PH_STEP;
    FMU_REQUIRE(phase == PH_INSTANTIATED || phase == PH_INIT || tunable_now,
                "parameter %s cannot be set in %s (only before initialization, in event mode (Model Exchange) "
                "or between steps (Co-Simulation))",
                FMU_PARAM_NAMES[i], FMU_PHASE_NAMES[phase]);
    FMU_REQUIRE(!FMU_FROZEN[i] || value == FMU_START[i],
                "parameter %s = %.17g cannot be used: it is frozen at %.17g in this FMU's generated code; "
                "export an unfrozen variant (halfcar export-fmu --unfreeze)",
                FMU_PARAM_NAMES[i], value, FMU_START[i]);
    FMU_REQUIRE(fmu_param_admits(i, value), "parameter %s = %.17g is not allowed: %s (%s) must be %s",
                FMU_PARAM_NAMES[i], value, FMU_PARAM_NAMES[i], FMU_PARAM_UNITS[i], FMU_ALLOWED[i]);
    m->d.p[i] = value;
    return fmi2OK;
}

static fmi2Status fmu_set_state(fmu_instance *m, int i, double value)
{
    const int phase = m->d.phase;
    FMU_REQUIRE(phase == PH_INSTANTIATED || phase == PH_INIT,
                "state %s can be set by fmi2SetReal only before initialization (not in %s); "
                "Model Exchange sets it with fmi2SetContinuousStates",
                FMU_STATE_NAMES[i], FMU_PHASE_NAMES[phase]);
    FMU_REQUIRE(isfinite(value), "state %s = %g must be finite", FMU_STATE_NAMES[i], value);
    m->d.y[i] = value;
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[])
{
    FMU_INSTANCE(c);
    int parameters_changed = 0;
    fmi2Status status = fmi2OK;
    for (size_t k = 0; k < nvr && status == fmi2OK; ++k) {
        if (fmu_is_param(vr[k])) {
            status = fmu_set_parameter(m, (int)(vr[k] - FMU_VR_PARAMS), value[k]);
            parameters_changed = 1;
        } else if (fmu_is_state(vr[k])) {
            status = fmu_set_state(m, (int)(vr[k] - FMU_VR_STATES), value[k]);
        } else {
            fmu_log(m, fmi2Error, "fmi2SetReal: value reference %u is not a parameter or a state", vr[k]);
            status = fmi2Error;
        }
    }
    if (parameters_changed) model_prepare(m->d.p, m->d.w); /* the work array always matches p */
    return status;
}

#define FMU_NO_VARIABLES_OF_TYPE(function, type)                                                           \
    FMU_INSTANCE(c);                                                                                         \
    (void)vr;                                                                                                \
    (void)value;                                                                                             \
    FMU_REQUIRE(nvr == 0, function ": this FMU has no " type " variables");                                 \
    return fmi2OK

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[])
{
    FMU_NO_VARIABLES_OF_TYPE("fmi2GetInteger", "Integer");
}
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[])
{
    FMU_NO_VARIABLES_OF_TYPE("fmi2GetBoolean", "Boolean");
}
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[])
{
    FMU_NO_VARIABLES_OF_TYPE("fmi2GetString", "String");
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[])
{
    FMU_NO_VARIABLES_OF_TYPE("fmi2SetInteger", "Integer");
}
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[])
{
    FMU_NO_VARIABLES_OF_TYPE("fmi2SetBoolean", "Boolean");
}
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[])
{
    FMU_NO_VARIABLES_OF_TYPE("fmi2SetString", "String");
}

/* ---------------------------------------------------------------- FMU states ---------- */

/* A serialized state: the GUID (so a state of another FMU is refused), then fmu_dynamic. */
#define FMU_GUID_BYTES sizeof(FMU_GUID)
#define FMU_SERIALIZED_BYTES (FMU_GUID_BYTES + sizeof(fmu_dynamic))

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    FMU_INSTANCE(c);
    FMU_REQUIRE(FMUstate != NULL, "fmi2GetFMUstate: FMUstate is NULL");
    if (*FMUstate == NULL) *FMUstate = m->allocate(1, sizeof(fmu_dynamic));
    FMU_REQUIRE(*FMUstate != NULL, "fmi2GetFMUstate: out of memory");
    memcpy(*FMUstate, &m->d, sizeof(fmu_dynamic));
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    FMU_INSTANCE(c);
    FMU_REQUIRE(FMUstate != NULL, "fmi2SetFMUstate: FMUstate is NULL");
    memcpy(&m->d, FMUstate, sizeof(fmu_dynamic));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    FMU_INSTANCE(c);
    if (FMUstate != NULL && *FMUstate != NULL) {
        m->release(*FMUstate);
        *FMUstate = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size)
{
    FMU_INSTANCE(c);
    (void)FMUstate;
    FMU_REQUIRE(size != NULL, "fmi2SerializedFMUstateSize: size is NULL");
    *size = FMU_SERIALIZED_BYTES;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size)
{
    FMU_INSTANCE(c);
    FMU_REQUIRE(FMUstate != NULL && size >= FMU_SERIALIZED_BYTES,
                "fmi2SerializeFMUstate: needs a state and %u bytes", (unsigned)FMU_SERIALIZED_BYTES);
    memcpy(serializedState, FMU_GUID, FMU_GUID_BYTES);
    memcpy(serializedState + FMU_GUID_BYTES, FMUstate, sizeof(fmu_dynamic));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate)
{
    FMU_INSTANCE(c);
    FMU_REQUIRE(FMUstate != NULL && size == FMU_SERIALIZED_BYTES &&
                    memcmp(serializedState, FMU_GUID, FMU_GUID_BYTES) == 0,
                "fmi2DeSerializeFMUstate: the bytes are not a serialized state of this FMU (GUID %s)", FMU_GUID);
    if (*FMUstate == NULL) *FMUstate = m->allocate(1, sizeof(fmu_dynamic));
    FMU_REQUIRE(*FMUstate != NULL, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(*FMUstate, serializedState + FMU_GUID_BYTES, sizeof(fmu_dynamic));
    return fmi2OK;
}

/* ---------------------------------------------------------- directional derivatives ---- */

/* d(unknowns)/d(knowns) . dv. Derivatives with respect to states: the generated Jacobian
 * (model_jac, exact; one-sided on a switching surface like the engine's). Anything else
 * (outputs, or parameters as knowns): a central difference of the generated functions. */
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[])
{
    FMU_INSTANCE(c);
    int exact = 1;
    for (size_t k = 0; k < nKnown; ++k) {
        FMU_REQUIRE(fmu_is_state(vKnown_ref[k]) || fmu_is_param(vKnown_ref[k]),
                    "fmi2GetDirectionalDerivative: known %u is not a state or a parameter", vKnown_ref[k]);
        exact &= fmu_is_state(vKnown_ref[k]);
    }
    for (size_t k = 0; k < nUnknown; ++k) {
        FMU_REQUIRE(fmu_is_deriv(vUnknown_ref[k]) || fmu_is_output(vUnknown_ref[k]),
                    "fmi2GetDirectionalDerivative: unknown %u is not a derivative or an output", vUnknown_ref[k]);
        exact &= fmu_is_deriv(vUnknown_ref[k]);
    }
    const fmu_dynamic *d = &m->d;
    if (exact) {
        double jac[FMU_NS * FMU_NS];
        unsigned unused = 0u;
        model_jac(d->t, d->y, d->w, HC_PHYSICAL, &unused, jac);
        for (size_t a = 0; a < nUnknown; ++a) {
            const double *row = jac + (size_t)(vUnknown_ref[a] - FMU_VR_DERIVS) * FMU_NS;
            double acc = 0.0;
            for (size_t b = 0; b < nKnown; ++b) acc += row[vKnown_ref[b] - FMU_VR_STATES] * dvKnown[b];
            dvUnknown[a] = acc;
        }
        return fmi2OK;
    }
    /* step: cbrt(eps) relative to the knowns' size, along the direction dv */
    double scale = 1.0, direction = 0.0, base[FMU_NVR];
    if (!fmu_values(m, d->t, d->y, d->w, 0, 0, base)) return fmi2Error;
    for (size_t b = 0; b < nKnown; ++b) {
        scale = fmax(scale, fabs(base[vKnown_ref[b]]));
        direction = fmax(direction, fabs(dvKnown[b]));
    }
    if (direction == 0.0) {
        for (size_t a = 0; a < nUnknown; ++a) dvUnknown[a] = 0.0;
        return fmi2OK;
    }
    const double h = cbrt(DBL_EPSILON) * scale / direction;
    double plus[FMU_NVR], minus[FMU_NVR];
    for (int side = 0; side < 2; ++side) {
        const double sign = side ? -1.0 : 1.0;
        double y[FMU_NS], p[FMU_NP1], w[MODEL_NWORK];
        memcpy(y, d->y, sizeof y);
        memcpy(p, d->p, sizeof p);
        for (size_t b = 0; b < nKnown; ++b) {
            if (fmu_is_state(vKnown_ref[b]))
                y[vKnown_ref[b] - FMU_VR_STATES] += sign * h * dvKnown[b];
            else
                p[vKnown_ref[b] - FMU_VR_PARAMS] += sign * h * dvKnown[b];
        }
        model_prepare(p, w);
        if (!fmu_values(m, d->t, y, w, 1, 1, side ? minus : plus)) return fmi2Error;
    }
    for (size_t a = 0; a < nUnknown; ++a)
        dvUnknown[a] = (plus[vUnknown_ref[a]] - minus[vUnknown_ref[a]]) / (2.0 * h);
    return fmi2OK;
}

/* ------------------------------------------------------------------ Model Exchange ---- */

#define FMU_REQUIRE_ME(function)                                                                    \
    FMU_INSTANCE(c);                                                                                 \
    FMU_REQUIRE(m->type == fmi2ModelExchange, function " is a Model Exchange function (this instance " \
                                                       "is Co-Simulation)")

fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    FMU_REQUIRE_ME("fmi2EnterEventMode");
    FMU_REQUIRE(m->d.phase == PH_EVENT || m->d.phase == PH_CONTINUOUS, "fmi2EnterEventMode in %s",
                FMU_PHASE_NAMES[m->d.phase]);
    m->d.phase = PH_EVENT;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo)
{
    FMU_REQUIRE_ME("fmi2NewDiscreteStates");
    FMU_REQUIRE(m->d.phase == PH_EVENT, "fmi2NewDiscreteStates in %s", FMU_PHASE_NAMES[m->d.phase]);
    FMU_REQUIRE(eventInfo != NULL, "fmi2NewDiscreteStates: eventInfo is NULL");
    /* no discrete states, no time events: the vector field is continuous at every switching surface */
    memset(eventInfo, 0, sizeof *eventInfo);
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    FMU_REQUIRE_ME("fmi2EnterContinuousTimeMode");
    FMU_REQUIRE(m->d.phase == PH_EVENT, "fmi2EnterContinuousTimeMode in %s", FMU_PHASE_NAMES[m->d.phase]);
    m->d.phase = PH_CONTINUOUS;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation)
{
    FMU_REQUIRE_ME("fmi2CompletedIntegratorStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    if (enterEventMode != NULL) *enterEventMode = fmi2False;
    if (terminateSimulation != NULL) *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time)
{
    FMU_REQUIRE_ME("fmi2SetTime");
    FMU_REQUIRE(isfinite(time), "fmi2SetTime: time = %g must be finite", time);
    m->d.t = time;
    return fmi2OK;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx)
{
    FMU_REQUIRE_ME("fmi2SetContinuousStates");
    FMU_REQUIRE(nx == FMU_NS, "fmi2SetContinuousStates: nx = %u, the model has %d states", (unsigned)nx, FMU_NS);
    if (!fmu_all_finite(x, FMU_NS)) {
        char state[512];
        fmu_describe_state(x, state, sizeof state);
        FMU_REQUIRE(0, "fmi2SetContinuousStates: the state is not finite at t = %.9g s: %s", m->d.t, state);
    }
    memcpy(m->d.y, x, sizeof(double) * FMU_NS);
    return fmi2OK;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx)
{
    FMU_REQUIRE_ME("fmi2GetDerivatives");
    FMU_REQUIRE(nx == FMU_NS, "fmi2GetDerivatives: nx = %u, the model has %d states", (unsigned)nx, FMU_NS);
    return fmu_derivatives(m, m->d.t, m->d.y, m->d.w, derivatives) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni)
{
    FMU_REQUIRE_ME("fmi2GetEventIndicators");
    FMU_REQUIRE(ni == FMU_NEVENT, "fmi2GetEventIndicators: ni = %u, this FMU has %d event indicators",
                (unsigned)ni, FMU_NEVENT);
#if FMU_NEVENT > 0
    model_switches(m->d.t, m->d.y, m->d.w, eventIndicators);
#else
    (void)eventIndicators;
#endif
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx)
{
    FMU_REQUIRE_ME("fmi2GetContinuousStates");
    FMU_REQUIRE(nx == FMU_NS, "fmi2GetContinuousStates: nx = %u, the model has %d states", (unsigned)nx, FMU_NS);
    memcpy(x, m->d.y, sizeof(double) * FMU_NS);
    return fmi2OK;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx)
{
    FMU_REQUIRE_ME("fmi2GetNominalsOfContinuousStates");
    FMU_REQUIRE(nx == FMU_NS, "fmi2GetNominalsOfContinuousStates: nx = %u, the model has %d states", (unsigned)nx,
                FMU_NS);
    for (int i = 0; i < FMU_NS; ++i) x_nominal[i] = 1.0;
    return fmi2OK;
}

/* ------------------------------------------------------------------- Co-Simulation ---- */

#define FMU_REQUIRE_CS(function)                                                                    \
    FMU_INSTANCE(c);                                                                                 \
    FMU_REQUIRE(m->type == fmi2CoSimulation, function " is a Co-Simulation function (this instance " \
                                                      "is Model Exchange)")

static const char *fmu_integration_failure(int status)
{
    switch (status) {
    case HC_NONFINITE: return "the state stopped being finite";
    case HC_STEP_COLLAPSE: return "the step size collapsed below 10 ulp of t";
    case HC_MAX_STEPS: return "the step budget ran out";
    case HC_BEYOND_BOUND: return "a state component left +-1e6: the motion diverges";
    case HC_STEP_RATE: return "more than 20000 steps within one forcing period";
    default: return "bad input to the integrator";
    }
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint)
{
    FMU_REQUIRE_CS("fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    fmu_dynamic *d = &m->d;
    FMU_REQUIRE(d->phase == PH_STEP, "fmi2DoStep in %s", FMU_PHASE_NAMES[d->phase]);
    FMU_REQUIRE(isfinite(communicationStepSize) && communicationStepSize >= 0.0,
                "fmi2DoStep: communicationStepSize = %g must be finite and >= 0", communicationStepSize);
    const double slack = 1e-12 * fmax(1.0, fabs(d->t));
    FMU_REQUIRE(fabs(currentCommunicationPoint - d->t) <= slack,
                "fmi2DoStep from t = %.17g s, but the FMU is at t = %.17g s", currentCommunicationPoint, d->t);
    if (communicationStepSize == 0.0) return fmi2OK;
    const double t_end = currentCommunicationPoint + communicationStepSize;
    double derived[MODEL_NDERIVED], maxabs[FMU_NS], y[FMU_NS];
    model_derived(d->p, derived); /* derived[0]: the forcing period */
    hc_run run;
    memset(&run, 0, sizeof run);
    run.method = HC_DOP853;
    run.rtol = d->rtol;
    run.atol = d->atol;
    run.h = d->h_next;
    run.events = 1;
    run.land_on_rejection = 1; /* as analysis.engine.integrate.LEVERS */
    run.restart_after_cut = 1;
    run.roots_to_resolution = 1;
    run.state_bound = 1e6;     /* the defaults of analysis.engine.solver.Solver */
    run.period = derived[0];
    run.max_steps_per_period = 20000;
    run.qr_dt = INFINITY;
    run.maxabs = maxabs;
    run.max_steps = (long)(FMU_STEPS_PER_PERIOD * fmax(1.0, communicationStepSize / derived[0])) + 1000;
    memcpy(y, d->y, sizeof y);
    const int status = hc_integrate(&run, d->w, currentCommunicationPoint, y, t_end);
    if (status != HC_OK) {
        char state[512];
        fmu_describe_state(y, state, sizeof state);
        fmu_log(m, fmi2Error, "integration failed at t = %.9g s: %s; last state %s", run.t,
                fmu_integration_failure(status), state);
        return fmi2Error;
    }
    memcpy(d->y, y, sizeof y);
    d->t = t_end;
    d->h_next = run.h;
    return fmi2OK;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[])
{
    FMU_REQUIRE_CS("fmi2SetRealInputDerivatives");
    (void)vr;
    (void)order;
    (void)value;
    FMU_REQUIRE(nvr == 0, "fmi2SetRealInputDerivatives: this FMU has no inputs");
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[])
{
    FMU_REQUIRE_CS("fmi2GetRealOutputDerivatives");
    (void)vr;
    (void)order;
    (void)value;
    FMU_REQUIRE(nvr == 0, "fmi2GetRealOutputDerivatives: maxOutputDerivativeOrder is 0");
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c)
{
    FMU_REQUIRE_CS("fmi2CancelStep");
    fmu_log(m, fmi2Error, "fmi2CancelStep: fmi2DoStep never returns fmi2Pending (it runs synchronously)");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    FMU_REQUIRE_CS("fmi2GetStatus");
    (void)s;
    (void)value;
    return fmi2Discard; /* fmi2DoStepStatus and fmi2PendingStatus concern asynchronous steps only */
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    FMU_REQUIRE_CS("fmi2GetRealStatus");
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = m->d.t;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value)
{
    FMU_REQUIRE_CS("fmi2GetIntegerStatus");
    (void)s;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value)
{
    FMU_REQUIRE_CS("fmi2GetBooleanStatus");
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value)
{
    FMU_REQUIRE_CS("fmi2GetStringStatus");
    (void)s;
    (void)value;
    return fmi2Discard;
}
