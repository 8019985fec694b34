/* FMI 3.0 co-simulation glue of a native FMU: the fixed part, identical for every model.
 *
 * Written for fmus.native (semiactive-cosim).  It does not know the model: it wraps the FMU's FMI 2.0
 * implementation (FMI3_WRAPPED_GLUE, e.g. fmi2_glue.c + law.c of a controller), compiled into the same
 * translation unit with its fmi2* functions renamed to fmi3_wrapped_fmi2* (so the binary exports the FMI 3.0
 * API only), and maps every FMI 3.0 call onto one FMI 2.0 call of it:
 *
 *   fmi3InstantiateCoSimulation   checks the instantiation token, fmi2Instantiate(fmi2CoSimulation) with the
 *                                 wrapped GUID; the FMI 2.0 logger is formatted here and passed to the
 *                                 FMI 3.0 logMessage callback
 *   fmi3EnterInitializationMode   fmi2SetupExperiment + fmi2EnterInitializationMode
 *   fmi3DoStep                    fmi2DoStep; never returns early, never asks for event handling
 *   fmi3Get/SetFloat64, Int32,    fmi2Get/SetReal, Integer, Boolean, String (value references are unique
 *   Boolean, String               across types in our FMUs, as FMI 3.0 requires); Boolean converted in
 *                                 chunks on the stack; the independent variable time (FMI3_TIME_VR) is read
 *                                 from fmi2GetRealStatus(fmi2LastSuccessfulTime)
 *   fmi3Get/Set/FreeFMUState,     the FMI 2.0 state functions (the state is the wrapped FMU's)
 *   (De)SerializeFMUState
 *   everything else               (model exchange, scheduled execution, clocks, event mode, other types,
 *                                 derivatives, configuration mode) logs and returns fmi3Error, or fmi3OK
 *                                 with nothing to do (zero continuous states and event indicators)
 *
 * The statuses are the wrapped ones (fmi2Error -> fmi3Error; fmi2Pending never happens: no asynchronous
 * steps).  fmi3_model.h (generated) gives FMI3_INSTANTIATION_TOKEN, FMI3_WRAPPED_GUID, FMI3_TIME_VR,
 * FMI3_MODEL_IDENTIFIER and FMI3_WRAPPED_GLUE.
 *
 * C99; no globals shared between instances (the wrapper's data lives in its Wrapper struct); memory is
 * allocated only in fmi3InstantiateCoSimulation (and by the wrapped FMU where it allocates), never in
 * fmi3DoStep.
 */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3_model.h"

/* The wrapped FMI 2.0 implementation, its API renamed: fmi2Functions.h names every function through
 * fmi2FullName(), so redefining that macro after the header renames the definitions that follow. */
#include "fmi2Functions.h"
#undef fmi2FullName
#define fmi2FullName(name) fmi3_wrapped_##name
#include FMI3_WRAPPED_GLUE

#include "fmi3Functions.h"

#define CHUNK 64 /* Boolean conversion buffer (values per chunk, on the stack) */
#define MESSAGE_SIZE 1024

typedef struct {
    fmi2Component inner;
    fmi2CallbackFunctions callbacks; /* logger: log_fmi2, componentEnvironment: this wrapper */
    fmi3LogMessageCallback log;
    fmi3InstanceEnvironment env;
    fmi2Boolean logging_on;
    char *resource_uri;
} Wrapper;

/* ---- logging ------------------------------------------------------------------------------------- */
/* FMI 2.0 call names at the start of the wrapped FMU's messages ("fmi2DoStep: ...") and the FMI 3.0 call the
 * importer made */
static const char *const RENAMED[][2] = {
    {"fmi2DoStep", "fmi3DoStep"}, {"fmi2Instantiate", "fmi3InstantiateCoSimulation"},
    {"fmi2EnterInitializationMode", "fmi3EnterInitializationMode"},
    {"fmi2ExitInitializationMode", "fmi3ExitInitializationMode"}, {"fmi2SetupExperiment", "fmi3EnterInitializationMode"},
    {"fmi2GetReal", "fmi3GetFloat64"}, {"fmi2SetReal", "fmi3SetFloat64"}, {"fmi2GetInteger", "fmi3GetInt32"},
    {"fmi2SetInteger", "fmi3SetInt32"}, {"fmi2GetBoolean", "fmi3GetBoolean"}, {"fmi2SetBoolean", "fmi3SetBoolean"},
    {"fmi2GetString", "fmi3GetString"}, {"fmi2SetString", "fmi3SetString"}, {"fmi2GetFMUstate", "fmi3GetFMUState"},
    {"fmi2SetFMUstate", "fmi3SetFMUState"}, {"fmi2SerializeFMUstate", "fmi3SerializeFMUState"},
    {"fmi2DeSerializeFMUstate", "fmi3DeserializeFMUState"}, {"fmi2Terminate", "fmi3Terminate"},
    {"fmi2Reset", "fmi3Reset"}};

/* The wrapped FMU's (variadic) FMI 2.0 log call, formatted and passed to the FMI 3.0 callback. */
static void log_fmi2(fmi2ComponentEnvironment env, fmi2String instance_name, fmi2Status status, fmi2String category,
                     fmi2String message, ...) {
    const Wrapper *w = (const Wrapper *)env;
    char text[MESSAGE_SIZE], renamed[MESSAGE_SIZE];
    const char *out = text;
    size_t k;
    va_list args;
    (void)instance_name;
    if (w == NULL || w->log == NULL) return;
    va_start(args, message);
    vsnprintf(text, sizeof(text), message, args);
    va_end(args);
    for (k = 0; k < sizeof(RENAMED) / sizeof(RENAMED[0]); k++) {
        const size_t n = strlen(RENAMED[k][0]);
        if (strncmp(text, RENAMED[k][0], n) == 0 && text[n] == ':') {
            snprintf(renamed, sizeof(renamed), "%s%s", RENAMED[k][1], text + n);
            out = renamed;
            break;
        }
    }
    w->log(w->env, (fmi3Status)status, category, out);
}

/* Errors of the wrapper itself (always reported, as the wrapped glue reports its errors). */
static fmi3Status fail(fmi3Instance instance, const char *call, const char *what) {
    const Wrapper *w = (const Wrapper *)instance;
    char text[MESSAGE_SIZE];
    if (w != NULL && w->log != NULL) {
        snprintf(text, sizeof(text), "%s: %s", call, what);
        w->log(w->env, fmi3Error, "logStatusError", text);
    }
    return fmi3Error;
}

#define INNER(instance) (((Wrapper *)(instance))->inner)
#define STATUS(call) ((fmi3Status)(call))
/* nValues must equal nValueReferences: the FMU has scalar variables only */
#define SCALARS_ONLY(instance, call, nvr, nv)                                                             \
    do {                                                                                               \
        if ((nvr) != (nv)) return fail((instance), (call), "nValues != nValueReferences (no arrays here)"); \
    } while (0)

/* file URI of a resource folder path (FMI 2.0 takes a URI, FMI 3.0 gives a path) */
static char *resource_uri(fmi3String path) {
    static const char hex[] = "0123456789ABCDEF";
    size_t n, k = 0, i;
    char *uri;
    if (path == NULL) return NULL;
    n = strlen(path);
    uri = (char *)malloc(7 + 3 * n + 1);
    if (uri == NULL) return NULL;
    memcpy(uri, "file://", 7);
    k = 7;
    for (i = 0; i < n; i++) {
        const unsigned char ch = (unsigned char)path[i];
        if (ch == '%' || ch == ' ' || ch == '#' || ch == '?' || ch < 0x20 || ch >= 0x7f) {
            uri[k++] = '%';
            uri[k++] = hex[ch >> 4];
            uri[k++] = hex[ch & 15];
        } else {
            uri[k++] = (char)ch;
        }
    }
    uri[k] = '\0';
    return uri;
}

/* ---- inquire version, logging -------------------------------------------------------------------- */
const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    ((Wrapper *)instance)->logging_on = loggingOn ? fmi2True : fmi2False;
    return STATUS(fmi2SetDebugLogging(INNER(instance), loggingOn ? fmi2True : fmi2False, nCategories, categories));
}

/* ---- creation and destruction -------------------------------------------------------------------- */
fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", FMI3_MODEL_IDENTIFIER " is co-simulation only");
    return NULL;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    Wrapper *w;
    char text[MESSAGE_SIZE];
    (void)earlyReturnAllowed; /* never returns early: allowed or not makes no difference */
    (void)requiredIntermediateVariables; (void)intermediateUpdate;
    if (eventModeUsed || nRequiredIntermediateVariables > 0) {
        if (logMessage != NULL)
            logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                       eventModeUsed ? FMI3_MODEL_IDENTIFIER " has no event mode (hasEventMode=\"false\")"
                                     : FMI3_MODEL_IDENTIFIER " provides no intermediate update");
        return NULL;
    }
    if (instantiationToken == NULL || strcmp(instantiationToken, FMI3_INSTANTIATION_TOKEN) != 0) {
        if (logMessage != NULL) {
            snprintf(text, sizeof(text), "instantiation token %s does not match %s",
                     instantiationToken ? instantiationToken : "(null)", FMI3_INSTANTIATION_TOKEN);
            logMessage(instanceEnvironment, fmi3Error, "logStatusError", text);
        }
        return NULL;
    }
    w = (Wrapper *)calloc(1, sizeof(Wrapper));
    if (w == NULL) return NULL;
    w->log = logMessage;
    w->env = instanceEnvironment;
    w->logging_on = loggingOn ? fmi2True : fmi2False;
    w->resource_uri = resource_uri(resourcePath);
    {   /* the FMI 2.0 struct has const members: initialised, then copied into place */
        const fmi2CallbackFunctions callbacks = {log_fmi2, calloc, free, NULL, w};
        memcpy(&w->callbacks, &callbacks, sizeof(callbacks));
    }
    w->inner = fmi2Instantiate(instanceName, fmi2CoSimulation, FMI3_WRAPPED_GUID, w->resource_uri, &w->callbacks,
                               visible ? fmi2True : fmi2False, w->logging_on);
    if (w->inner == NULL) {
        free(w->resource_uri);
        free(w);
        return NULL;
    }
    return w;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible; (void)loggingOn;
    (void)clockUpdate; (void)lockPreemption; (void)unlockPreemption;
    if (logMessage != NULL)
        logMessage(instanceEnvironment, fmi3Error, "logStatusError", FMI3_MODEL_IDENTIFIER " is co-simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    Wrapper *w = (Wrapper *)instance;
    if (w == NULL) return;
    fmi2FreeInstance(w->inner);
    free(w->resource_uri);
    free(w);
}

/* ---- initialization, termination, reset ---------------------------------------------------------- */
fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    fmi2Status status = fmi2SetupExperiment(INNER(instance), toleranceDefined ? fmi2True : fmi2False, tolerance,
                                            startTime, stopTimeDefined ? fmi2True : fmi2False, stopTime);
    if (status > fmi2Warning) return STATUS(status);
    return STATUS(fmi2EnterInitializationMode(INNER(instance)));
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return STATUS(fmi2ExitInitializationMode(INNER(instance))); /* then Step Mode (no event mode) */
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return fail(instance, "fmi3EnterEventMode", "this FMU has no event mode");
}

fmi3Status fmi3Terminate(fmi3Instance instance) { return STATUS(fmi2Terminate(INNER(instance))); }

fmi3Status fmi3Reset(fmi3Instance instance) { return STATUS(fmi2Reset(INNER(instance))); }

/* ---- variables ----------------------------------------------------------------------------------- */
fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    size_t k, start = 0;
    SCALARS_ONLY(instance, "fmi3GetFloat64", nValueReferences, nValues);
    for (k = 0; k <= nValueReferences; k++) { /* runs of model variables, the independent variable alone */
        if (k < nValueReferences && valueReferences[k] != FMI3_TIME_VR) continue;
        if (k > start) {
            fmi2Status status = fmi2GetReal(INNER(instance), valueReferences + start, k - start, values + start);
            if (status > fmi2Warning) return STATUS(status);
        }
        if (k < nValueReferences) {
            fmi2Status status = fmi2GetRealStatus(INNER(instance), fmi2LastSuccessfulTime, values + k);
            if (status > fmi2Warning) return fail(instance, "fmi3GetFloat64", "the time is not available");
        }
        start = k + 1;
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    size_t k;
    SCALARS_ONLY(instance, "fmi3SetFloat64", nValueReferences, nValues);
    for (k = 0; k < nValueReferences; k++)
        if (valueReferences[k] == FMI3_TIME_VR) return fail(instance, "fmi3SetFloat64", "time cannot be set");
    return STATUS(fmi2SetReal(INNER(instance), valueReferences, nValueReferences, values));
}

/* fmi3Int32 and fmi2Integer are both 32-bit ints on every platform FMI supports */
typedef char int32_is_fmi2Integer[sizeof(fmi3Int32) == sizeof(fmi2Integer) ? 1 : -1];

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    SCALARS_ONLY(instance, "fmi3GetInt32", nValueReferences, nValues);
    return STATUS(fmi2GetInteger(INNER(instance), valueReferences, nValueReferences, (fmi2Integer *)values));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    SCALARS_ONLY(instance, "fmi3SetInt32", nValueReferences, nValues);
    return STATUS(fmi2SetInteger(INNER(instance), valueReferences, nValueReferences, (const fmi2Integer *)values));
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    fmi2Boolean buffer[CHUNK];
    size_t start, k;
    SCALARS_ONLY(instance, "fmi3GetBoolean", nValueReferences, nValues);
    for (start = 0; start < nValueReferences; start += CHUNK) {
        const size_t n = nValueReferences - start < CHUNK ? nValueReferences - start : CHUNK;
        const fmi2Status status = fmi2GetBoolean(INNER(instance), valueReferences + start, n, buffer);
        if (status > fmi2Warning) return STATUS(status);
        for (k = 0; k < n; k++) values[start + k] = buffer[k] != fmi2False;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    fmi2Boolean buffer[CHUNK];
    size_t start, k;
    SCALARS_ONLY(instance, "fmi3SetBoolean", nValueReferences, nValues);
    for (start = 0; start < nValueReferences; start += CHUNK) {
        const size_t n = nValueReferences - start < CHUNK ? nValueReferences - start : CHUNK;
        fmi2Status status;
        for (k = 0; k < n; k++) buffer[k] = values[start + k] ? fmi2True : fmi2False;
        status = fmi2SetBoolean(INNER(instance), valueReferences + start, n, buffer);
        if (status > fmi2Warning) return STATUS(status);
    }
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         fmi3String values[], size_t nValues) {
    SCALARS_ONLY(instance, "fmi3GetString", nValueReferences, nValues);
    return STATUS(fmi2GetString(INNER(instance), valueReferences, nValueReferences, values));
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const fmi3String values[], size_t nValues) {
    SCALARS_ONLY(instance, "fmi3SetString", nValueReferences, nValues);
    return STATUS(fmi2SetString(INNER(instance), valueReferences, nValueReferences, values));
}

/* the types this FMU has no variables of: nothing to get or set */
#define NO_VARIABLES(name, type, qualifier)                                                                  \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences, \
                    qualifier type values[], size_t nValues) {                                               \
        (void)valueReferences;                                                                               \
        (void)values;                                                                                        \
        (void)nValues;                                                                                       \
        if (nValueReferences == 0) return fmi3OK;                                                            \
        return fail(instance, #name, "this FMU has no " #type " variables");                                 \
    }
NO_VARIABLES(fmi3GetFloat32, fmi3Float32, )
NO_VARIABLES(fmi3GetInt8, fmi3Int8, )
NO_VARIABLES(fmi3GetUInt8, fmi3UInt8, )
NO_VARIABLES(fmi3GetInt16, fmi3Int16, )
NO_VARIABLES(fmi3GetUInt16, fmi3UInt16, )
NO_VARIABLES(fmi3GetUInt32, fmi3UInt32, )
NO_VARIABLES(fmi3GetInt64, fmi3Int64, )
NO_VARIABLES(fmi3GetUInt64, fmi3UInt64, )
NO_VARIABLES(fmi3SetFloat32, fmi3Float32, const)
NO_VARIABLES(fmi3SetInt8, fmi3Int8, const)
NO_VARIABLES(fmi3SetUInt8, fmi3UInt8, const)
NO_VARIABLES(fmi3SetInt16, fmi3Int16, const)
NO_VARIABLES(fmi3SetUInt16, fmi3UInt16, const)
NO_VARIABLES(fmi3SetUInt32, fmi3UInt32, const)
NO_VARIABLES(fmi3SetInt64, fmi3Int64, const)
NO_VARIABLES(fmi3SetUInt64, fmi3UInt64, const)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3GetBinary", "this FMU has no Binary variables");
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    (void)valueReferences; (void)valueSizes; (void)values; (void)nValues;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3SetBinary", "this FMU has no Binary variables");
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Clock values[]) {
    (void)valueReferences; (void)values;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3GetClock", "this FMU has no clocks");
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Clock values[]) {
    (void)valueReferences; (void)values;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3SetClock", "this FMU has no clocks");
}

/* ---- dependencies, FMU state, derivatives -------------------------------------------------------- */
fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference; (void)nDependencies;
    return fail(instance, "fmi3GetNumberOfVariableDependencies", "not provided (see <ModelStructure>)");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent; (void)elementIndicesOfDependent; (void)independents; (void)elementIndicesOfIndependents;
    (void)dependencyKinds; (void)nDependencies;
    return fail(instance, "fmi3GetVariableDependencies", "not provided (see <ModelStructure>)");
}

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return STATUS(fmi2GetFMUstate(INNER(instance), FMUState));
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    return STATUS(fmi2SetFMUstate(INNER(instance), FMUState));
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    return STATUS(fmi2FreeFMUstate(INNER(instance), FMUState));
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    return STATUS(fmi2SerializedFMUstateSize(INNER(instance), FMUState, size));
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    return STATUS(fmi2SerializeFMUstate(INNER(instance), FMUState, (fmi2Byte *)serializedState, size));
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    return STATUS(fmi2DeSerializeFMUstate(INNER(instance), (const fmi2Byte *)serializedState, size, FMUState));
}

#define NO_DERIVATIVES(name)                                                                                  \
    fmi3Status name(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,             \
                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,  \
                    fmi3Float64 sensitivity[], size_t nSensitivity) {                                         \
        (void)unknowns;                                                                                      \
        (void)nUnknowns;                                                                                     \
        (void)knowns;                                                                                        \
        (void)nKnowns;                                                                                       \
        (void)seed;                                                                                          \
        (void)nSeed;                                                                                         \
        (void)sensitivity;                                                                                   \
        (void)nSensitivity;                                                                                  \
        return fail(instance, #name, "not provided");                                                        \
    }
NO_DERIVATIVES(fmi3GetDirectionalDerivative)
NO_DERIVATIVES(fmi3GetAdjointDerivative)

/* ---- configuration mode, clocks, discrete states (none of them here) ----------------------------- */
fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return fail(instance, "fmi3EnterConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return fail(instance, "fmi3ExitConfigurationMode", "this FMU has no structural parameters");
}

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, fmi3Float64 intervals[],
                                  fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)intervals; (void)qualifiers;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3GetIntervalDecimal", "this FMU has no clocks");
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)valueReferences; (void)counters; (void)resolutions; (void)qualifiers;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3GetIntervalFraction", "this FMU has no clocks");
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, fmi3Float64 shifts[]) {
    (void)valueReferences; (void)shifts;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3GetShiftDecimal", "this FMU has no clocks");
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)counters; (void)resolutions;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3GetShiftFraction", "this FMU has no clocks");
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                  size_t nValueReferences, const fmi3Float64 intervals[]) {
    (void)valueReferences; (void)intervals;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3SetIntervalDecimal", "this FMU has no clocks");
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                   size_t nValueReferences, const fmi3UInt64 counters[],
                                   const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)counters; (void)resolutions;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3SetIntervalFraction", "this FMU has no clocks");
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                               size_t nValueReferences, const fmi3Float64 shifts[]) {
    (void)valueReferences; (void)shifts;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3SetShiftDecimal", "this FMU has no clocks");
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                size_t nValueReferences, const fmi3UInt64 counters[],
                                const fmi3UInt64 resolutions[]) {
    (void)valueReferences; (void)counters; (void)resolutions;
    return nValueReferences == 0 ? fmi3OK : fail(instance, "fmi3SetShiftFraction", "this FMU has no clocks");
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return fail(instance, "fmi3EvaluateDiscreteStates", "not provided (no event mode)");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate; (void)terminateSimulation; (void)nominalsOfContinuousStatesChanged;
    (void)valuesOfContinuousStatesChanged; (void)nextEventTimeDefined; (void)nextEventTime;
    return fail(instance, "fmi3UpdateDiscreteStates", "not provided (no event mode)");
}

/* ---- model exchange (not provided: co-simulation only) ------------------------------------------- */
fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return fail(instance, "fmi3EnterContinuousTimeMode", "co-simulation only");
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint; (void)enterEventMode; (void)terminateSimulation;
    return fail(instance, "fmi3CompletedIntegratorStep", "co-simulation only");
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return fail(instance, "fmi3SetTime", "co-simulation only");
}

#define NO_STATES(name, qualifier)                                                                \
    fmi3Status name(fmi3Instance instance, qualifier fmi3Float64 values[], size_t n) {            \
        (void)values;                                                                             \
        return n == 0 ? fmi3OK : fail(instance, #name, "co-simulation only (no continuous states)"); \
    }
NO_STATES(fmi3SetContinuousStates, const)
NO_STATES(fmi3GetContinuousStateDerivatives, )
NO_STATES(fmi3GetEventIndicators, )
NO_STATES(fmi3GetContinuousStates, )
NO_STATES(fmi3GetNominalsOfContinuousStates, )

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)instance;
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)instance;
    *nContinuousStates = 0;
    return fmi3OK;
}

/* ---- co-simulation ------------------------------------------------------------------------------- */
fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return fail(instance, "fmi3EnterStepMode", "no event mode: the FMU is in step mode after initialization");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    (void)valueReferences; (void)nValueReferences; (void)orders; (void)values; (void)nValues;
    return fail(instance, "fmi3GetOutputDerivatives", "not provided (maxOutputDerivativeOrder=\"0\")");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint, fmi3Float64 communicationStepSize,
                      fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
                      fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn, fmi3Float64 *lastSuccessfulTime) {
    const fmi2Status status = fmi2DoStep(INNER(instance), currentCommunicationPoint, communicationStepSize,
                                         noSetFMUStatePriorToCurrentPoint ? fmi2True : fmi2False);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False; /* never: the whole step or an error */
    *lastSuccessfulTime = status <= fmi2Warning ? currentCommunicationPoint + communicationStepSize
                                                : currentCommunicationPoint;
    return STATUS(status);
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference; (void)activationTime;
    return fail(instance, "fmi3ActivateModelPartition", "co-simulation only (no scheduled execution)");
}
