/* FMI 2.0 co-simulation layer over one model (cosim_fmu.h): the same file serves every native FMU.
 *
 * Every call checks its instance, its phase in the FMI call sequence and its
 * arguments; a violation returns fmi2Error with a logged reason naming the
 * function, never a crash. Parameters are checked against their declared
 * ranges at fmi2ExitInitializationMode (fmi2Error naming the variable, the
 * value and the range); inputs are checked to be finite at every fmi2DoStep.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cosim_fmu.h"

enum { PHASE_INSTANTIATED = 0, PHASE_INITIALIZATION = 1, PHASE_STEP_COMPLETE = 2, PHASE_TERMINATED = 3,
       PHASE_ERROR = 4 };

static const char *PHASE_NAMES[] = {"instantiated", "initialization mode", "step complete", "terminated", "error"};

#define ALLOW(...) ((const int[]){__VA_ARGS__, -1})
#define TIME_TOLERANCE 1e-9
#define SNAPSHOT_MAGIC 0x434f534dU /* "COSM" */

typedef struct {
    unsigned int magic;
    unsigned int size;
    char guid[64];
} SnapshotHeader;

const char *cosim_real_text(double value, char *text, size_t size) {
    int precision;
    if (isnan(value)) return strncpy(text, "nan", size);
    if (isinf(value)) return strncpy(text, value > 0 ? "inf" : "-inf", size);
    for (precision = 1; precision <= 17; precision++) { /* the shortest text that reads back as the value */
        snprintf(text, size, "%.*g", precision, value);
        if (strtod(text, NULL) == value) break;
    }
    if (strpbrk(text, ".en") == NULL && strlen(text) + 2 < size) strcat(text, ".0");
    return text;
}

void cosim_gather(const Instance *instance, const unsigned int *index, int n, double *out, int finite_only) {
    int k;
    for (k = 0; k < n; k++) {
        double value = instance->data.reals[index[k]];
        out[k] = finite_only && !isfinite(value) ? 0.0 : value;
    }
}

void cosim_scatter(Instance *instance, const unsigned int *index, int n, const double *values) {
    int k;
    for (k = 0; k < n; k++) instance->data.reals[index[k]] = values[k];
}

void cosim_log(const Instance *instance, fmi2Status status, const char *format, ...) {
    char message[2048];
    va_list args;
    if (instance == NULL || instance->callbacks.logger == NULL) return;
    if (status == fmi2OK && !instance->logging) return;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    instance->callbacks.logger(instance->callbacks.componentEnvironment, instance->name, status,
                               status == fmi2OK ? "logAll" : (status == fmi2Warning ? "logWarning" : "logError"),
                               "%s", message);
}

/* The phase check every function starts with; logs and returns 0 when the call is not allowed now. */
static int allowed(Instance *instance, const char *function, const int *phases) {
    int k;
    if (instance == NULL) return 0;
    for (k = 0; phases[k] >= 0; k++) {
        if (instance->data.phase == phases[k]) return 1;
    }
    cosim_log(instance, fmi2Error, "%s called in %s: not allowed there", function, PHASE_NAMES[instance->data.phase]);
    return 0;
}

static fmi2Status fail(Instance *instance, int to_error) {
    if (to_error) instance->data.phase = PHASE_ERROR;
    return fmi2Error;
}

static const VariableInfo *variable(Instance *instance, const char *function, fmi2ValueReference vr,
                                    VariableType type) {
    static const char *TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};
    if (vr >= N_VARIABLES || VARIABLES[vr].type != type) {
        cosim_log(instance, fmi2Error, "%s: value reference %u is not a %s variable of %s", function, vr,
                  TYPE_NAMES[type], MODEL_IDENTIFIER);
        return NULL;
    }
    return &VARIABLES[vr];
}

static void set_start_values(Instance *instance) {
    size_t k;
    for (k = 0; k < N_VARIABLES; k++) {
        const VariableInfo *v = &VARIABLES[k];
        switch (v->type) {
        case TYPE_REAL: instance->data.reals[v->index] = v->start; break;
        case TYPE_INTEGER: instance->data.integers[v->index] = (int)v->start; break;
        case TYPE_BOOLEAN: instance->data.booleans[v->index] = v->start != 0.0; break;
        case TYPE_STRING:
            strncpy(instance->data.strings[v->index], v->start_text, COSIM_MAX_STRING - 1);
            instance->data.strings[v->index][COSIM_MAX_STRING - 1] = '\0';
            break;
        }
    }
    memset(instance->data.state, 0, sizeof instance->data.state);
    instance->data.time = 0.0;
    instance->data.last_step = 0.0;
    instance->data.outputs_valid = 0;
}

void *cosim_allocate(const Instance *instance, size_t size) {
    return instance->callbacks.allocateMemory != NULL ? instance->callbacks.allocateMemory(1, size) : calloc(1, size);
}

void cosim_free(const Instance *instance, void *pointer) {
    if (instance->callbacks.freeMemory != NULL && instance->callbacks.allocateMemory != NULL) {
        instance->callbacks.freeMemory(pointer);
    } else {
        free(pointer);
    }
}

/* -- inquiry --------------------------------------------------------------------------------- */
const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *instance = (Instance *)c;
    (void)nCategories;
    (void)categories;
    if (instance == NULL) return fmi2Error;
    instance->logging = loggingOn != fmi2False;
    return fmi2OK;
}

/* -- life cycle ------------------------------------------------------------------------------ */
fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    Instance *instance;
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL || functions->logger == NULL) return NULL;
    if (instanceName == NULL || instanceName[0] == '\0') {
        functions->logger(functions->componentEnvironment, "?", fmi2Error, "logError",
                          "fmi2Instantiate: the instance name must not be empty");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logError",
                          "fmi2Instantiate: %s is a co-simulation FMU only", MODEL_IDENTIFIER);
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logError",
                          "fmi2Instantiate: GUID %s does not match this binary's %s", fmuGUID ? fmuGUID : "(null)",
                          MODEL_GUID);
        return NULL;
    }
    instance = functions->allocateMemory != NULL ? (Instance *)functions->allocateMemory(1, sizeof(Instance))
                                                 : (Instance *)calloc(1, sizeof(Instance));
    if (instance == NULL) {
        functions->logger(functions->componentEnvironment, instanceName, fmi2Error, "logError",
                          "fmi2Instantiate: out of memory (%zu bytes)", sizeof(Instance));
        return NULL;
    }
    memset(instance, 0, sizeof *instance);
    strncpy(instance->name, instanceName, sizeof instance->name - 1);
    instance->callbacks = *functions;
    instance->logging = loggingOn != fmi2False;
    set_start_values(instance);
    instance->data.phase = PHASE_INSTANTIATED;
    return instance;
}

/* The model lets go of what it holds outside the FMU state (MODEL.release), once. */
static void release_model(Instance *instance) {
    if (MODEL.release != NULL) MODEL.release(instance);
    instance->model_private = NULL;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return;
    release_model(instance);
    cosim_free(instance, instance);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    Instance *instance = (Instance *)c;
    (void)toleranceDefined;
    (void)tolerance;
    if (!allowed(instance, "fmi2SetupExperiment", ALLOW(PHASE_INSTANTIATED))) return fmi2Error;
    if (!isfinite(startTime) || (stopTimeDefined && !(stopTime >= startTime))) {
        cosim_log(instance, fmi2Error, "fmi2SetupExperiment: start time %g s, stop time %g s: the start must be "
                  "finite and the stop time not before it", startTime, stopTime);
        return fmi2Error;
    }
    instance->data.time = startTime;
    instance->data.last_step = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (!allowed(instance, "fmi2EnterInitializationMode", ALLOW(PHASE_INSTANTIATED))) return fmi2Error;
    instance->data.phase = PHASE_INITIALIZATION;
    return fmi2OK;
}

/* Every parameter against its declared range: one error message listing each one outside it. Returns their count. */
static int parameter_problems(Instance *instance) {
    char message[4096] = "cannot initialise: ";
    size_t k, used = strlen(message);
    int problems = 0;
    for (k = 0; k < N_VARIABLES; k++) {
        const VariableInfo *v = &VARIABLES[k];
        double value;
        int below, above;
        if (v->causality != CAUSALITY_PARAMETER || (v->type != TYPE_REAL && v->type != TYPE_INTEGER)) continue;
        value = v->type == TYPE_REAL ? instance->data.reals[v->index] : (double)instance->data.integers[v->index];
        below = v->has_min && (v->min_open ? !(value > v->min) : !(value >= v->min));
        above = v->has_max && (v->max_open ? !(value < v->max) : !(value <= v->max));
        if (!isfinite(value) || below || above) {
            char range[128], text[40];
            if (v->has_min && v->has_max) {
                snprintf(range, sizeof range, " in %s%g, %g%s", v->min_open ? "(" : "[", v->min, v->max,
                         v->max_open ? ")" : "]");
            } else if (v->has_min) {
                snprintf(range, sizeof range, " %s %g", v->min_open ? ">" : ">=", v->min);
            } else if (v->has_max) {
                snprintf(range, sizeof range, " %s %g", v->max_open ? "<" : "<=", v->max);
            } else {
                range[0] = '\0';
            }
            if (v->type == TYPE_REAL) cosim_real_text(value, text, sizeof text);
            else snprintf(text, sizeof text, "%d", (int)value);
            if (used < sizeof message)
                used += (size_t)snprintf(message + used, sizeof message - used, "%s%s = %s: must be a finite number%s",
                                         problems ? "; " : "", v->name, text, range);
            problems++;
        }
    }
    if (problems) cosim_log(instance, fmi2Error, "%s", message);
    return problems;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (!allowed(instance, "fmi2ExitInitializationMode", ALLOW(PHASE_INITIALIZATION))) return fmi2Error;
    if (parameter_problems(instance) > 0 || MODEL.setup(instance) != 0) return fail(instance, 1);
    instance->data.outputs_valid = 0;
    instance->data.phase = PHASE_STEP_COMPLETE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (!allowed(instance, "fmi2Terminate", ALLOW(PHASE_STEP_COMPLETE, PHASE_ERROR)))
        return fmi2Error;
    release_model(instance);
    instance->data.phase = PHASE_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *instance = (Instance *)c;
    if (instance == NULL) return fmi2Error;
    release_model(instance);
    set_start_values(instance);
    instance->data.phase = PHASE_INSTANTIATED;
    return fmi2OK;
}

/* -- values ---------------------------------------------------------------------------------- */
static int refresh_outputs(Instance *instance) {
    int failed;
    if (instance->data.outputs_valid) return 0;
    failed = instance->data.phase == PHASE_INSTANTIATED || instance->data.phase == PHASE_INITIALIZATION
                 ? MODEL.initial_outputs(instance)
                 : MODEL.outputs(instance);
    if (!failed) instance->data.outputs_valid = 1;
    return failed;
}

#define GETTER_PHASES ALLOW(PHASE_INITIALIZATION, PHASE_STEP_COMPLETE, PHASE_TERMINATED, PHASE_ERROR)

static int settable(Instance *instance, const char *function, const VariableInfo *v) {
    int phase = instance->data.phase;
    if (v->causality == CAUSALITY_OUTPUT) {
        cosim_log(instance, fmi2Error, "%s: %s is an output: it cannot be set", function, v->name);
        return 0;
    }
    if (v->causality == CAUSALITY_PARAMETER && phase != PHASE_INSTANTIATED && phase != PHASE_INITIALIZATION) {
        cosim_log(instance, fmi2Error, "%s: %s is a fixed parameter: it can be set only before "
                  "fmi2ExitInitializationMode", function, v->name);
        return 0;
    }
    return 1;
}

#define SET_PHASES ALLOW(PHASE_INSTANTIATED, PHASE_INITIALIZATION, PHASE_STEP_COMPLETE)

/* The eight Get/Set functions: one body each for getting and setting (FMI_GETTER, FMI_SETTER); the types
 * differ only in the value array and in how one value is read or stored (store_* refuse a bad one). */
#define FMI_GETTER(Name, FmiType, TYPE, READ)                                                                    \
    fmi2Status fmi2Get##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, FmiType value[]) {      \
        Instance *instance = (Instance *)c;                                                                      \
        size_t k;                                                                                                \
        if (!allowed(instance, "fmi2Get" #Name, GETTER_PHASES)) return fmi2Error;                                \
        if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;                                          \
        for (k = 0; k < nvr; k++) {                                                                              \
            const VariableInfo *v = variable(instance, "fmi2Get" #Name, vr[k], TYPE);                           \
            if (v == NULL) return fmi2Error;                                                                     \
            if (v->causality == CAUSALITY_OUTPUT && refresh_outputs(instance) != 0) return fail(instance, 1);   \
            value[k] = READ;                                                                                     \
        }                                                                                                        \
        return fmi2OK;                                                                                           \
    }

#define FMI_SETTER(Name, FmiType, TYPE, STORE)                                                                   \
    fmi2Status fmi2Set##Name(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const FmiType value[]) { \
        Instance *instance = (Instance *)c;                                                                      \
        size_t k;                                                                                                \
        if (!allowed(instance, "fmi2Set" #Name, SET_PHASES)) return fmi2Error;                                   \
        if (nvr > 0 && (vr == NULL || value == NULL)) return fmi2Error;                                          \
        for (k = 0; k < nvr; k++) {                                                                              \
            const VariableInfo *v = variable(instance, "fmi2Set" #Name, vr[k], TYPE);                           \
            if (v == NULL || !settable(instance, "fmi2Set" #Name, v) || !STORE(instance, v, value[k]))         \
                return fmi2Error;                                                                                \
        }                                                                                                        \
        instance->data.outputs_valid = 0;                                                                        \
        return fmi2OK;                                                                                           \
    }

static int store_real(Instance *instance, const VariableInfo *v, fmi2Real value) {
    instance->data.reals[v->index] = value;
    return 1;
}

static int store_integer(Instance *instance, const VariableInfo *v, fmi2Integer value) {
    instance->data.integers[v->index] = value;
    return 1;
}

static int store_boolean(Instance *instance, const VariableInfo *v, fmi2Boolean value) {
    instance->data.booleans[v->index] = value != fmi2False;
    return 1;
}

static int store_string(Instance *instance, const VariableInfo *v, fmi2String value) {
    if (value == NULL || strlen(value) >= COSIM_MAX_STRING) {
        cosim_log(instance, fmi2Error, "fmi2SetString: %s: the value must be a string shorter than %d bytes",
                  v->name, COSIM_MAX_STRING);
        return 0;
    }
    strcpy(instance->data.strings[v->index], value);
    return 1;
}

FMI_GETTER(Real, fmi2Real, TYPE_REAL, instance->data.reals[v->index])
FMI_GETTER(Integer, fmi2Integer, TYPE_INTEGER, instance->data.integers[v->index])
FMI_GETTER(Boolean, fmi2Boolean, TYPE_BOOLEAN, instance->data.booleans[v->index] ? fmi2True : fmi2False)
FMI_GETTER(String, fmi2String, TYPE_STRING, instance->data.strings[v->index])
FMI_SETTER(Real, fmi2Real, TYPE_REAL, store_real)
FMI_SETTER(Integer, fmi2Integer, TYPE_INTEGER, store_integer)
FMI_SETTER(Boolean, fmi2Boolean, TYPE_BOOLEAN, store_boolean)
FMI_SETTER(String, fmi2String, TYPE_STRING, store_string)

/* -- stepping -------------------------------------------------------------------------------- */
static int inputs_finite(Instance *instance) {
    size_t k;
    for (k = 0; k < N_VARIABLES; k++) {
        const VariableInfo *v = &VARIABLES[k];
        if (v->causality == CAUSALITY_INPUT && v->type == TYPE_REAL && !isfinite(instance->data.reals[v->index])) {
            char text[40];
            cosim_log(instance, fmi2Error, "input %s = %s at t = %.6g s: must be a finite number", v->name,
                      cosim_real_text(instance->data.reals[v->index], text, sizeof text), instance->data.time);
            return 0;
        }
    }
    return 1;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    Instance *instance = (Instance *)c;
    double t = currentCommunicationPoint, h = communicationStepSize;
    double before[N_STATE > 0 ? N_STATE : 1];
    int result;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(instance, "fmi2DoStep", ALLOW(PHASE_STEP_COMPLETE))) return fmi2Error;
    if (!(isfinite(h) && h > 0.0)) {
        cosim_log(instance, fmi2Error, "fmi2DoStep: communication step size = %g s at t = %.9g s: must be a finite "
                  "number > 0", h, t);
        return fmi2Error;
    }
    if (!isfinite(t) || fabs(t - instance->data.time) > TIME_TOLERANCE * fmax(1.0, fabs(instance->data.time))) {
        char asked[40], at[40];
        cosim_log(instance, fmi2Error, "fmi2DoStep from t = %s s, but the FMU is at t = %s s: a step must start where "
                  "the previous one ended (or at the experiment's start time)", cosim_real_text(t, asked, sizeof asked),
                  cosim_real_text(instance->data.time, at, sizeof at));
        return fmi2Error;
    }
    if (!inputs_finite(instance)) return fmi2Error;
    memcpy(before, instance->data.state, sizeof before); /* a failed step leaves the state at its start */
    result = MODEL.step(instance, t, h);
    if (result != 0) {
        memcpy(instance->data.state, before, sizeof before);
        instance->data.outputs_valid = 0;
        return result == COSIM_DISCARD ? fmi2Discard : fmi2Error;
    }
    instance->data.time = t + h;
    instance->data.last_step = h;
    instance->data.outputs_valid = 0;
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *instance = (Instance *)c;
    cosim_log(instance, fmi2Error, "fmi2CancelStep: doStep never runs asynchronously here");
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    cosim_log((Instance *)c, fmi2Error, "fmi2SetRealInputDerivatives: not supported (canInterpolateInputs=false)");
    return fmi2Error;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr; (void)nvr; (void)order; (void)value;
    cosim_log((Instance *)c, fmi2Error, "fmi2GetRealOutputDerivatives: not supported (maxOutputDerivativeOrder=0)");
    return fmi2Error;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown; (void)dvUnknown;
    cosim_log((Instance *)c, fmi2Error, "fmi2GetDirectionalDerivative: not supported");
    return fmi2Error;
}

/* -- status ---------------------------------------------------------------------------------- */
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s; (void)value;
    cosim_log((Instance *)c, fmi2Error, "fmi2GetStatus: no asynchronous doStep, no status to ask for");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || value == NULL) return fmi2Error;
    if (s == fmi2LastSuccessfulTime) {
        *value = instance->data.time;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || value == NULL) return fmi2Error;
    if (s == fmi2Terminated) {
        *value = instance->data.phase == PHASE_ERROR ? fmi2True : fmi2False;
        return fmi2OK;
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c; (void)s; (void)value;
    return fmi2Discard;
}

/* -- FMU state ------------------------------------------------------------------------------- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *instance = (Instance *)c;
    Snapshot *copy;
    if (!allowed(instance, "fmi2GetFMUstate", GETTER_PHASES)) return fmi2Error;
    if (FMUstate == NULL) return fmi2Error;
    copy = *FMUstate != NULL ? (Snapshot *)*FMUstate
                             : (Snapshot *)cosim_allocate(instance, sizeof(Snapshot));
    if (copy == NULL) {
        cosim_log(instance, fmi2Error, "fmi2GetFMUstate: out of memory");
        return fmi2Error;
    }
    memcpy(copy, &instance->data, sizeof(Snapshot));
    *FMUstate = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || FMUstate == NULL) return fmi2Error;
    memcpy(&instance->data, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Instance *instance = (Instance *)c;
    if (instance == NULL || FMUstate == NULL) return fmi2Error;
    if (*FMUstate != NULL) cosim_free(instance, *FMUstate);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate;
    if (c == NULL || size == NULL) return fmi2Error;
    *size = sizeof(SnapshotHeader) + sizeof(Snapshot);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Instance *instance = (Instance *)c;
    SnapshotHeader header;
    if (instance == NULL || FMUstate == NULL || serializedState == NULL) return fmi2Error;
    if (size < sizeof header + sizeof(Snapshot)) {
        cosim_log(instance, fmi2Error, "fmi2SerializeFMUstate: %zu bytes given, %zu needed", size,
                  sizeof header + sizeof(Snapshot));
        return fmi2Error;
    }
    memset(&header, 0, sizeof header);
    header.magic = SNAPSHOT_MAGIC;
    header.size = (unsigned int)sizeof(Snapshot);
    strncpy(header.guid, MODEL_GUID, sizeof header.guid - 1);
    memcpy(serializedState, &header, sizeof header);
    memcpy(serializedState + sizeof header, FMUstate, sizeof(Snapshot));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Instance *instance = (Instance *)c;
    SnapshotHeader header;
    Snapshot *copy;
    if (instance == NULL || serializedState == NULL || FMUstate == NULL) return fmi2Error;
    if (size != sizeof header + sizeof(Snapshot)) {
        cosim_log(instance, fmi2Error, "fmi2DeSerializeFMUstate: %zu bytes, a state of %s has %zu", size,
                  MODEL_IDENTIFIER, sizeof header + sizeof(Snapshot));
        return fmi2Error;
    }
    memcpy(&header, serializedState, sizeof header);
    header.guid[sizeof header.guid - 1] = '\0';
    if (header.magic != SNAPSHOT_MAGIC || header.size != sizeof(Snapshot) || strcmp(header.guid, MODEL_GUID) != 0) {
        cosim_log(instance, fmi2Error, "fmi2DeSerializeFMUstate: the bytes are not a state of this FMU (GUID %s)",
                  MODEL_GUID);
        return fmi2Error;
    }
    copy = *FMUstate != NULL ? (Snapshot *)*FMUstate
                             : (Snapshot *)cosim_allocate(instance, sizeof(Snapshot));
    if (copy == NULL) return fmi2Error;
    memcpy(copy, serializedState + sizeof header, sizeof(Snapshot));
    if (copy->phase < PHASE_INSTANTIATED || copy->phase > PHASE_ERROR) {
        cosim_log(instance, fmi2Error, "fmi2DeSerializeFMUstate: corrupt state (phase %d)", copy->phase);
        if (*FMUstate == NULL) cosim_free(instance, copy);
        return fmi2Error;
    }
    *FMUstate = copy;
    return fmi2OK;
}
