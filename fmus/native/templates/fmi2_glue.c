/* FMI 2.0 co-simulation glue of a native controller FMU: the fixed part, identical for every controller.
 *
 * Written for fmus.native (semiactive-cosim).  The controller-specific part is in law.h / law.c: the
 * variable layout (value references, start values, input names), the state struct LawState and
 * law_reset() / law_step().  This file maps the FMI 2.0 calls onto them:
 *
 *   fmi2ExitInitializationMode  limits from the parameters, law_reset(), one law_step() (outputs at t0)
 *   fmi2DoStep                  a NaN/inf input or a step other than LAW_SAMPLE_TIME is logged and returns
 *                               fmi2Error; else one law_step()
 *   fmi2Get/SetFMUstate         a copy of the instance's model data (plain values, no pointers)
 *
 * C99; no globals shared between instances (all state lives in the Instance struct); memory is
 * allocated only in fmi2Instantiate and fmi2GetFMUstate, never in fmi2DoStep; deterministic.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "law.h"

#define OUTPUT_VR0 (LAW_N_INPUTS)
#define PARAM_VR0 (LAW_N_INPUTS + LAW_N_OUTPUTS)
#define BOOLEAN_VR0 (LAW_N_REALS) /* value references continue after the Reals (as in the pythonfmu FMU) */
#define STATE_MAGIC 0x4c415731u   /* "LAW1" */

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_TERMINATED, MODE_ERROR } Mode;

/* Everything an FMU state holds: plain values, no pointers, so a struct copy is a state copy. */
typedef struct {
    unsigned magic;
    unsigned size;
    Mode mode;
    fmi2Real time;
    fmi2Real r[LAW_N_REALS];
    fmi2Boolean b[LAW_N_BOOLEANS > 0 ? LAW_N_BOOLEANS : 1];
    LawLimits limits;
    LawState law;
} ModelData;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    fmi2Boolean logging_on;
    ModelData d;
} Instance;

static const fmi2Real START_REAL[LAW_N_REALS] = LAW_START_REAL;
static const fmi2Boolean START_BOOLEAN[LAW_N_BOOLEANS > 0 ? LAW_N_BOOLEANS : 1] = LAW_START_BOOLEAN;
static const char *const INPUT_NAMES[LAW_N_INPUTS] = LAW_INPUT_NAMES;

/* ---- helpers ------------------------------------------------------------------------------------- */
/* Errors and warnings are always reported; other messages only with logging on. */
#define LOG(s, status, category, ...)                                                                  \
    do {                                                                                               \
        if ((s)->logger != NULL && ((status) != fmi2OK || (s)->logging_on))                           \
            (s)->logger((s)->env, (s)->name, (status), (category), __VA_ARGS__);                      \
    } while (0)

static void set_start_values(ModelData *d) {
    memset(d, 0, sizeof(*d));
    d->magic = STATE_MAGIC;
    d->size = (unsigned)sizeof(ModelData);
    d->mode = MODE_INSTANTIATED;
    memcpy(d->r, START_REAL, sizeof(d->r));
    memcpy(d->b, START_BOOLEAN, sizeof(d->b));
}

/* Index of the first NaN or infinite input, or -1. */
static int first_bad_input(const ModelData *d) {
    int i;
    for (i = 0; i < LAW_N_INPUTS; i++)
        if (!isfinite(d->r[i])) return i;
    return -1;
}

static fmi2Status reject_bad_inputs(Instance *s, fmi2Real t) {
    int bad = first_bad_input(&s->d);
    if (bad < 0) return fmi2OK;
    LOG(s, fmi2Error, "logStatusError", "input %s is %g at t=%.6g s", INPUT_NAMES[bad], s->d.r[bad], t);
    return fmi2Error;
}

/* Actuator limits from the parameters damper_c_min, damper_c_max, arb_torque_max, arb_lever. */
static fmi2Status configure(Instance *s) {
    ModelData *d = &s->d;
    const fmi2Real c_min = d->r[PARAM_VR0], c_max = d->r[PARAM_VR0 + 1];
    const fmi2Real torque = d->r[PARAM_VR0 + 2], lever = d->r[PARAM_VR0 + 3];
    if (!(isfinite(c_min) && isfinite(c_max) && isfinite(torque) && isfinite(lever) && c_min >= 0.0 &&
          c_min <= c_max && torque >= 0.0 && lever > 0.0)) {
        LOG(s, fmi2Error, "logStatusError",
            "bad parameters: need 0 <= damper_c_min <= damper_c_max, arb_torque_max >= 0, arb_lever > 0 "
            "(got %g, %g, %g, %g)", c_min, c_max, torque, lever);
        return fmi2Error;
    }
    d->limits.c_min = c_min;
    d->limits.c_max = c_max;
    d->limits.c_nominal = 0.5 * (c_min + c_max); /* c^0, thesis (5.5) */
    d->limits.f_max = torque / lever;             /* ARB force limit at the wheel */
    d->limits.on_off = LAW_N_BOOLEANS > 0 && d->b[0] ? 1 : 0;
    return fmi2OK;
}

/* One sample of the law: inputs (value references 0..) -> outputs (OUTPUT_VR0..). */
static void command(ModelData *d) { law_step(&d->law, &d->limits, d->r, d->r + OUTPUT_VR0); }

static int usable(Instance *s, const char *call) {
    if (s->d.mode == MODE_ERROR) {
        LOG(s, fmi2Error, "logStatusError", "%s: the instance is in the error state (reset it or set a state)", call);
        return 0;
    }
    return 1;
}

/* ---- common functions ---------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    (void)nCategories;
    (void)categories;
    ((Instance *)c)->logging_on = loggingOn;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *s;
    size_t n;
    fmi2CallbackLogger logger = functions != NULL ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions != NULL ? functions->componentEnvironment : NULL;
    (void)fmuResourceLocation;
    (void)visible;
    if (instanceName == NULL) instanceName = "";
    if (fmuType != fmi2CoSimulation) {
        if (logger) logger(env, instanceName, fmi2Error, "logStatusError", "%s", LAW_MODEL_IDENTIFIER " is co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, LAW_GUID) != 0) {
        if (logger) logger(env, instanceName, fmi2Error, "logStatusError", "GUID %s does not match %s",
                           fmuGUID ? fmuGUID : "(null)", LAW_GUID);
        return NULL;
    }
    s = (Instance *)calloc(1, sizeof(Instance));
    if (s == NULL) return NULL;
    n = strlen(instanceName) + 1;
    s->name = (char *)malloc(n);
    if (s->name == NULL) {
        free(s);
        return NULL;
    }
    memcpy(s->name, instanceName, n);
    s->logger = logger;
    s->env = env;
    s->logging_on = loggingOn;
    set_start_values(&s->d);
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (s == NULL) return;
    free(s->name);
    free(s);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    ((Instance *)c)->d.time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    if (s->d.mode != MODE_INSTANTIATED) {
        LOG(s, fmi2Error, "logStatusError", "fmi2EnterInitializationMode: not in the instantiated state");
        return fmi2Error;
    }
    s->d.mode = MODE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *s = (Instance *)c;
    fmi2Status status;
    if (s->d.mode != MODE_INITIALIZATION) {
        LOG(s, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: not in initialization mode");
        return fmi2Error;
    }
    status = configure(s);
    if (status == fmi2OK) status = reject_bad_inputs(s, s->d.time);
    if (status != fmi2OK) {
        s->d.mode = MODE_ERROR;
        return status;
    }
    law_reset(&s->d.law, &s->d.limits);
    command(&s->d); /* the outputs at the start time, as the pythonfmu FMU computes them */
    s->d.mode = MODE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Instance *)c)->d.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    set_start_values(&((Instance *)c)->d);
    return fmi2OK;
}

/* ---- variables ----------------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= LAW_N_REALS) {
            LOG(s, fmi2Error, "logStatusError", "fmi2GetReal: no Real variable with value reference %u", (unsigned)vr[k]);
            return fmi2Error;
        }
        value[k] = s->d.r[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        const fmi2ValueReference r = vr[k];
        const int input = r < LAW_N_INPUTS;
        const int parameter = r >= PARAM_VR0 && r < LAW_N_REALS;
        if (!input && !(parameter && (s->d.mode == MODE_INSTANTIATED || s->d.mode == MODE_INITIALIZATION))) {
            LOG(s, fmi2Error, "logStatusError", "fmi2SetReal: variable with value reference %u cannot be set %s",
                (unsigned)r, parameter ? "after initialization (fixed parameter)" : "(not an input or parameter)");
            return fmi2Error;
        }
        s->d.r[r] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (vr[k] < BOOLEAN_VR0 || vr[k] >= BOOLEAN_VR0 + LAW_N_BOOLEANS) {
            LOG(s, fmi2Error, "logStatusError", "fmi2GetBoolean: no Boolean variable with value reference %u", (unsigned)vr[k]);
            return fmi2Error;
        }
        value[k] = s->d.b[vr[k] - BOOLEAN_VR0];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (vr[k] < BOOLEAN_VR0 || vr[k] >= BOOLEAN_VR0 + LAW_N_BOOLEANS ||
            !(s->d.mode == MODE_INSTANTIATED || s->d.mode == MODE_INITIALIZATION)) {
            LOG(s, fmi2Error, "logStatusError", "fmi2SetBoolean: value reference %u is not a settable Boolean now", (unsigned)vr[k]);
            return fmi2Error;
        }
        s->d.b[vr[k] - BOOLEAN_VR0] = value[k];
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2GetInteger: this FMU has no Integer variables");
    return fmi2Error;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2SetInteger: this FMU has no Integer variables");
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2GetString: this FMU has no String variables");
    return fmi2Error;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    (void)vr;
    (void)value;
    if (nvr == 0) return fmi2OK;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2SetString: this FMU has no String variables");
    return fmi2Error;
}

/* ---- FMU state ----------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *s = (Instance *)c;
    ModelData *copy = (ModelData *)*state;
    if (copy == NULL) {
        copy = (ModelData *)malloc(sizeof(ModelData));
        if (copy == NULL) {
            LOG(s, fmi2Error, "logStatusError", "fmi2GetFMUstate: out of memory");
            return fmi2Error;
        }
    }
    *copy = s->d;
    *state = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *s = (Instance *)c;
    const ModelData *copy = (const ModelData *)state;
    if (copy == NULL || copy->magic != STATE_MAGIC || copy->size != sizeof(ModelData)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2SetFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    s->d = *copy;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    if (state != NULL) {
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate state, size_t *size) {
    (void)c;
    (void)state;
    *size = sizeof(ModelData);
    return fmi2OK;
}

/* The serialised state is the bytes of ModelData: valid on the same binary (platform and build). */
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate state, fmi2Byte bytes[], size_t size) {
    Instance *s = (Instance *)c;
    if (state == NULL || size < sizeof(ModelData)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2SerializeFMUstate: need %u bytes", (unsigned)sizeof(ModelData));
        return fmi2Error;
    }
    memcpy(bytes, state, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte bytes[], size_t size, fmi2FMUstate *state) {
    Instance *s = (Instance *)c;
    ModelData copy;
    if (size != sizeof(ModelData)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: %u bytes is not a state of this FMU", (unsigned)size);
        return fmi2Error;
    }
    memcpy(&copy, bytes, sizeof(ModelData));
    if (copy.magic != STATE_MAGIC || copy.size != sizeof(ModelData)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    if (*state == NULL) {
        *state = malloc(sizeof(ModelData));
        if (*state == NULL) return fmi2Error;
    }
    memcpy(*state, &copy, sizeof(ModelData));
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref;
    (void)nUnknown;
    (void)vKnown_ref;
    (void)nKnown;
    (void)dvKnown;
    (void)dvUnknown;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2GetDirectionalDerivative: not provided");
    return fmi2Error;
}

/* ---- co-simulation ------------------------------------------------------------------------------- */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2SetRealInputDerivatives: cannot interpolate inputs");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2GetRealOutputDerivatives: not provided");
    return fmi2Error;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *s = (Instance *)c;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!usable(s, "fmi2DoStep")) return fmi2Error;
    if (s->d.mode != MODE_STEPPING) {
        LOG(s, fmi2Error, "logStatusError", "fmi2DoStep: not initialized");
        return fmi2Error;
    }
    /* FMI 2.0 4.2.2: communicationStepSize > 0; a sampled law runs only at its design sample time */
    if (!(communicationStepSize > 0.0) || (LAW_SAMPLE_TIME > 0.0
            && fabs(communicationStepSize - LAW_SAMPLE_TIME) > 1e-9 * LAW_SAMPLE_TIME)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2DoStep: communication step %.17g s is not the design sample "
            "time %.17g s of this controller", communicationStepSize, (double)LAW_SAMPLE_TIME);
        s->d.mode = MODE_ERROR;
        return fmi2Error;
    }
    /* a rejected step keeps the outputs of the last valid one; the instance enters the error state */
    if (reject_bad_inputs(s, currentCommunicationPoint) != fmi2OK) {
        s->d.mode = MODE_ERROR;
        return fmi2Error;
    }
    command(&s->d);
    s->d.time = currentCommunicationPoint + communicationStepSize;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    LOG((Instance *)c, fmi2Error, "logStatusError", "fmi2CancelStep: steps are never asynchronous");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *value) {
    (void)c;
    (void)kind;
    *value = fmi2OK;
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *value) {
    Instance *s = (Instance *)c;
    if (kind == fmi2LastSuccessfulTime) {
        *value = s->d.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *value) {
    (void)c;
    (void)kind;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *value) {
    (void)c;
    (void)kind;
    (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *value) {
    (void)c;
    (void)kind;
    (void)value;
    return fmi2Discard;
}
