/* plant_fmi2.c -- FMI 2.0 co-simulation glue of the native plant FMUs (Vehicle, Road), semiactive-cosim.
 *
 * The model side is a model adapter (plant_fmu.h).  This file maps the FMI 2.0 calls onto it:
 *
 *   fmi2ExitInitializationMode  NaN/inf inputs refused; fmu_initialize (parameters checked: a bad one is
 *                               refused with fmi2Error and a message naming it); the outputs at the start
 *   fmi2DoStep                  a step size <= 0 or not finite, or a NaN/inf input, is logged and refused with
 *                               fmi2Error (the outputs keep the last valid values; the instance is in the error
 *                               state until fmi2Reset or fmi2SetFMUstate); else one fmu_do_step
 *   fmi2Get/SetFMUstate         a copy of the instance's plain-value data (variables, mode, time, FmuModel)
 *
 * C99; no globals shared between instances (all state lives in the Instance struct); memory is allocated
 * only in fmi2Instantiate, fmi2SetString, fmi2ExitInitializationMode (resources) and fmi2GetFMUstate /
 * fmi2DeSerializeFMUstate, never in fmi2DoStep; deterministic.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "plant_fmu.h"

#define STATE_MAGIC 0x504c4e31u /* "PLN1" */
#define MESSAGE_SIZE 1024
#define N_BOOLEANS_ALLOC (FMU_N_BOOLEANS > 0 ? FMU_N_BOOLEANS : 1)
#define N_STRINGS_ALLOC (FMU_N_STRINGS > 0 ? FMU_N_STRINGS : 1)

typedef enum { MODE_INSTANTIATED, MODE_INITIALIZATION, MODE_STEPPING, MODE_TERMINATED, MODE_ERROR } Mode;

/* Everything an FMU state holds: plain values, no pointers, so a struct copy is a state copy.  The String
 * parameters are not part of it (fixed after initialisation, as in the pythonfmu FMUs). */
typedef struct {
    unsigned magic;
    unsigned size;
    Mode mode;
    fmi2Real time;
    fmi2Real r[FMU_N_REALS];
    fmi2Boolean b[N_BOOLEANS_ALLOC];
    FmuModel model;
} ModelData;

typedef struct {
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    char *resource_dir; /* file system path of the FMU's resources/ folder ("" if unknown) */
    fmi2Boolean logging_on;
    char *s[N_STRINGS_ALLOC];
    FmuResources res;
    ModelData d;
} Instance;

static const fmi2Real START_REAL[FMU_N_REALS] = FMU_START_REAL;
static const unsigned char REAL_KIND[FMU_N_REALS] = FMU_REAL_KIND;
static const char *const REAL_NAMES[FMU_N_REALS] = FMU_REAL_NAMES;
static const fmi2Boolean START_BOOLEAN[N_BOOLEANS_ALLOC] = FMU_START_BOOLEAN;
static const char *const START_STRING[N_STRINGS_ALLOC] = FMU_START_STRING;

/* ---- helpers ------------------------------------------------------------------------------------- */
/* Errors and warnings are always reported; other messages only with logging on. */
#define LOG(s, status, category, ...)                                                                  \
    do {                                                                                               \
        if ((s)->logger != NULL && ((status) != fmi2OK || (s)->logging_on))                           \
            (s)->logger((s)->env, (s)->name, (status), (category), __VA_ARGS__);                      \
    } while (0)

static char *copy_text(const char *text) {
    const size_t n = strlen(text) + 1;
    char *out = (char *)malloc(n);
    if (out != NULL) memcpy(out, text, n);
    return out;
}

/* The path of a file:// URI (RFC 8089: file:///p, file://localhost/p, file:/p), %XX decoded. */
static char *uri_to_path(const char *uri) {
    const char *p = uri;
    char *out, *q;
    if (uri == NULL) return copy_text("");
    if (strncmp(p, "file://localhost/", 17) == 0) p += 16;
    else if (strncmp(p, "file:///", 8) == 0) p += 7;
    else if (strncmp(p, "file:/", 6) == 0) p += 5;
    out = (char *)malloc(strlen(p) + 1);
    if (out == NULL) return NULL;
    for (q = out; *p; p++) {
        if (p[0] == '%' && p[1] && p[2]) {
            char hex[3] = {p[1], p[2], 0};
            *q++ = (char)strtol(hex, NULL, 16);
            p += 2;
        } else {
            *q++ = *p;
        }
    }
    *q = 0;
    return out;
}

static void set_start_values(ModelData *d) {
    memset(d, 0, sizeof(*d));
    d->magic = STATE_MAGIC;
    d->size = (unsigned)sizeof(ModelData);
    d->mode = MODE_INSTANTIATED;
    memcpy(d->r, START_REAL, sizeof(d->r));
    memcpy(d->b, START_BOOLEAN, sizeof(d->b));
}

static int reset_strings(Instance *s) {
    int k;
    for (k = 0; k < FMU_N_STRINGS; k++) {
        free(s->s[k]);
        s->s[k] = copy_text(START_STRING[k]);
        if (s->s[k] == NULL) return -1;
    }
    return 0;
}

/* Value reference of the first NaN or infinite input, or -1. */
static int first_bad_input(const ModelData *d) {
    int i;
    for (i = 0; i < FMU_N_REALS; i++)
        if (REAL_KIND[i] == FMU_INPUT && !isfinite(d->r[i])) return i;
    return -1;
}

static fmi2Status reject_bad_inputs(Instance *s, fmi2Real t) {
    const int bad = first_bad_input(&s->d);
    if (bad < 0) return fmi2OK;
    LOG(s, fmi2Error, "logStatusError", "input %s is %g at t=%.6g s", REAL_NAMES[bad], s->d.r[bad], t);
    return fmi2Error;
}

static int usable(Instance *s, const char *call) {
    if (s->d.mode == MODE_ERROR) {
        LOG(s, fmi2Error, "logStatusError", "%s: the instance is in the error state (reset it or set a state)", call);
        return 0;
    }
    return 1;
}

static int settable_now(const Instance *s) { return s->d.mode == MODE_INSTANTIATED || s->d.mode == MODE_INITIALIZATION; }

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

static void free_instance(Instance *s) {
    int k;
    fmu_release(&s->res);
    for (k = 0; k < N_STRINGS_ALLOC; k++) free(s->s[k]);
    free(s->resource_dir);
    free(s->name);
    free(s);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *s;
    fmi2CallbackLogger logger = functions != NULL ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions != NULL ? functions->componentEnvironment : NULL;
    (void)visible;
    if (instanceName == NULL) instanceName = "";
    if (fmuType != fmi2CoSimulation) {
        if (logger) logger(env, instanceName, fmi2Error, "logStatusError", "%s", FMU_MODEL_IDENTIFIER " is co-simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) {
        if (logger) logger(env, instanceName, fmi2Error, "logStatusError", "GUID %s does not match %s",
                           fmuGUID ? fmuGUID : "(null)", FMU_GUID);
        return NULL;
    }
    s = (Instance *)calloc(1, sizeof(Instance));
    if (s == NULL) return NULL;
    s->name = copy_text(instanceName);
    s->resource_dir = uri_to_path(fmuResourceLocation);
    s->logger = logger;
    s->env = env;
    s->logging_on = loggingOn;
    if (s->name == NULL || s->resource_dir == NULL || reset_strings(s) != 0) {
        if (logger) logger(env, instanceName, fmi2Error, "logStatusError", "fmi2Instantiate: out of memory");
        free_instance(s);
        return NULL;
    }
    set_start_values(&s->d);
    return s;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c != NULL) free_instance((Instance *)c);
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
    char message[MESSAGE_SIZE];
    if (s->d.mode != MODE_INITIALIZATION) {
        LOG(s, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: not in initialization mode");
        return fmi2Error;
    }
    if (reject_bad_inputs(s, s->d.time) != fmi2OK) {
        s->d.mode = MODE_ERROR;
        return fmi2Error;
    }
    message[0] = 0;
    fmu_release(&s->res);
    if (fmu_initialize(&s->d.model, &s->res, s->d.r, s->d.b, (const char *const *)s->s, s->resource_dir, message,
                       sizeof message) != 0) {
        LOG(s, fmi2Error, "logStatusError", "fmi2ExitInitializationMode: %s", message);
        s->d.mode = MODE_ERROR;
        return fmi2Error;
    }
    fmu_publish_initial(&s->d.model, &s->res, s->d.r);
    s->d.mode = MODE_STEPPING;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ((Instance *)c)->d.mode = MODE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *s = (Instance *)c;
    fmu_release(&s->res);
    set_start_values(&s->d);
    if (reset_strings(s) != 0) {
        LOG(s, fmi2Error, "logStatusError", "fmi2Reset: out of memory");
        return fmi2Error;
    }
    return fmi2OK;
}

/* ---- variables ----------------------------------------------------------------------------------- */
fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (vr[k] >= FMU_N_REALS) {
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
        const int input = r < FMU_N_REALS && REAL_KIND[r] == FMU_INPUT;
        const int parameter = r < FMU_N_REALS && REAL_KIND[r] == FMU_PARAMETER;
        if (!input && !(parameter && settable_now(s))) {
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
        if (vr[k] < FMU_BOOLEAN_VR0 || vr[k] >= FMU_BOOLEAN_VR0 + FMU_N_BOOLEANS) {
            LOG(s, fmi2Error, "logStatusError", "fmi2GetBoolean: no Boolean variable with value reference %u", (unsigned)vr[k]);
            return fmi2Error;
        }
        value[k] = s->d.b[vr[k] - FMU_BOOLEAN_VR0];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (vr[k] < FMU_BOOLEAN_VR0 || vr[k] >= FMU_BOOLEAN_VR0 + FMU_N_BOOLEANS || !settable_now(s)) {
            LOG(s, fmi2Error, "logStatusError", "fmi2SetBoolean: value reference %u is not a settable Boolean now", (unsigned)vr[k]);
            return fmi2Error;
        }
        s->d.b[vr[k] - FMU_BOOLEAN_VR0] = value[k];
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
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        if (vr[k] < FMU_STRING_VR0 || vr[k] >= FMU_STRING_VR0 + FMU_N_STRINGS) {
            LOG(s, fmi2Error, "logStatusError", "fmi2GetString: no String variable with value reference %u", (unsigned)vr[k]);
            return fmi2Error;
        }
        value[k] = s->s[vr[k] - FMU_STRING_VR0];
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Instance *s = (Instance *)c;
    size_t k;
    for (k = 0; k < nvr; k++) {
        char *text;
        if (vr[k] < FMU_STRING_VR0 || vr[k] >= FMU_STRING_VR0 + FMU_N_STRINGS || !settable_now(s) || value[k] == NULL) {
            LOG(s, fmi2Error, "logStatusError", "fmi2SetString: value reference %u is not a settable String now", (unsigned)vr[k]);
            return fmi2Error;
        }
        text = copy_text(value[k]);
        if (text == NULL) {
            LOG(s, fmi2Error, "logStatusError", "fmi2SetString: out of memory");
            return fmi2Error;
        }
        free(s->s[vr[k] - FMU_STRING_VR0]);
        s->s[vr[k] - FMU_STRING_VR0] = text;
    }
    return fmi2OK;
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

static int valid_state(const ModelData *d) { return d->magic == STATE_MAGIC && d->size == sizeof(ModelData); }

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *s = (Instance *)c;
    const ModelData *copy = (const ModelData *)state;
    if (copy == NULL || !valid_state(copy)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2SetFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    if (!fmu_state_matches(&copy->model, &s->res)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2SetFMUstate: the state was saved with other resources "
            "(another scenario) than this instance has loaded");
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
    if (!valid_state(&copy)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: not a state of this FMU");
        return fmi2Error;
    }
    if (*state == NULL) {
        *state = malloc(sizeof(ModelData));
        if (*state == NULL) {
            LOG(s, fmi2Error, "logStatusError", "fmi2DeSerializeFMUstate: out of memory");
            return fmi2Error;
        }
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
    /* a refused step keeps the outputs of the last valid one; the instance enters the error state */
    if (!(communicationStepSize > 0.0) || !isfinite(communicationStepSize) || !isfinite(currentCommunicationPoint)) {
        LOG(s, fmi2Error, "logStatusError", "fmi2DoStep: communication step size %g at t=%g s: must be a positive number",
            communicationStepSize, currentCommunicationPoint);
        s->d.mode = MODE_ERROR;
        return fmi2Error;
    }
    if (reject_bad_inputs(s, currentCommunicationPoint) != fmi2OK) {
        s->d.mode = MODE_ERROR;
        return fmi2Error;
    }
    fmu_do_step(&s->d.model, &s->res, s->d.r, currentCommunicationPoint, communicationStepSize);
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
