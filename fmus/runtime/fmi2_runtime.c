/* fmi2_runtime.c - the FMI 2.0 Co-Simulation functions, written once for every
 * fixed-sample model of the project (see model.h and README.md).
 *
 * Reading order: the instance and its states; logging; the state machine
 * (which function is allowed in which state, in one table); instantiation and
 * initialization; get/set by value reference; doStep; what is not supported.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "model.h"

/* ---- the instance --------------------------------------------------------- */

/* FMI 2.0 Co-Simulation states (spec section 4.2.4), as bits so that the set
 * of states a function is allowed in is one mask. */
typedef enum {
    STATE_INSTANTIATED = 1 << 0,
    STATE_INITIALIZATION = 1 << 1,
    STATE_STEP_COMPLETE = 1 << 2,
    STATE_STEP_FAILED = 1 << 3,
    STATE_TERMINATED = 1 << 4,
    STATE_ERROR = 1 << 5,
    STATE_FATAL = 1 << 6
} InstanceState;

/* Log categories (the same list goes into every modelDescription.xml). */
enum { CATEGORY_ERROR = 1 << 0, CATEGORY_WARNING = 1 << 1, CATEGORY_EVENTS = 1 << 2 };
static const char *const CATEGORY_NAMES[] = {"logStatusError", "logStatusWarning", "logEvents"};
#define N_CATEGORIES 3

struct Runtime {
    fmi2CallbackFunctions callbacks; /* copied: the master's struct may not outlive the call */
    char *instanceName;
    char *resourceLocation;
    bool loggingOn;
    unsigned enabledCategories;
    InstanceState state;
    double startTime;
    double time; /* of the last completed communication point (s) */
    ModelData *data;
};

typedef struct Runtime Instance;

const char *runtime_instance_name(const Runtime *rt) { return rt->instanceName; }
const char *runtime_resource_location(const Runtime *rt) { return rt->resourceLocation; }

/* ---- logging ------------------------------------------------------------------ */

static unsigned category_bit(const char *category) {
    for (int i = 0; i < N_CATEGORIES; i++) {
        if (strcmp(category, CATEGORY_NAMES[i]) == 0) return 1u << i;
    }
    return 0;
}

static void vlog(const Instance *inst, fmi2Status status, const char *category, const char *format, va_list args) {
    if (inst == NULL || inst->callbacks.logger == NULL) return;
    bool always = status == fmi2Error || status == fmi2Fatal;
    if (!always && !(inst->loggingOn && (inst->enabledCategories & category_bit(category)))) return;
    /* The logger's message is itself a printf format (FMI 2.0, 2.1.5). Pass the
     * formatted text as that format, with every '%' doubled, and no arguments:
     * masters that cannot read C varargs (Python's ctypes) still get the text. */
    char message[1024], escaped[2 * sizeof message];
    vsnprintf(message, sizeof message, format, args);
    size_t j = 0;
    for (size_t i = 0; message[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (message[i] == '%') escaped[j++] = '%';
        escaped[j++] = message[i];
    }
    escaped[j] = '\0';
    inst->callbacks.logger(inst->callbacks.componentEnvironment, inst->instanceName, status, category, escaped);
}

void runtime_log(const Runtime *rt, fmi2Status status, const char *category, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vlog(rt, status, category, format, args);
    va_end(args);
}

fmi2Status runtime_parameter_problem(const Runtime *rt, int32_t code, const char *const *texts, size_t n) {
    if (code == 0) return fmi2OK;
    const char *text = (code >= 1 && (size_t)code <= n) ? texts[code - 1] : "unknown parameter problem";
    runtime_log(rt, fmi2Error, "logStatusError", "invalid parameter %s", text);
    return fmi2Error;
}

static void log_error(const Instance *inst, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vlog(inst, fmi2Error, "logStatusError", format, args);
    va_end(args);
}

/* ---- the state machine -------------------------------------------------------- */

#define ANY_STATE (STATE_INSTANTIATED | STATE_INITIALIZATION | STATE_STEP_COMPLETE | STATE_STEP_FAILED | \
                   STATE_TERMINATED | STATE_ERROR | STATE_FATAL)
#define CAN_GET (STATE_INITIALIZATION | STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED | STATE_ERROR)
#define CAN_SET (STATE_INSTANTIATED | STATE_INITIALIZATION | STATE_STEP_COMPLETE)

/* Is `function` allowed now? If not, log why and move to the error state. */
static bool allowed(Instance *inst, const char *function, unsigned states) {
    if (inst == NULL) return false;
    if (inst->state & states) return true;
    log_error(inst, "%s: not allowed in the current state (%d)", function, (int)inst->state);
    if (inst->state != STATE_FATAL) inst->state = STATE_ERROR;
    return false;
}

/* Fold a model's status into the instance's state. */
static fmi2Status after_model(Instance *inst, fmi2Status status) {
    if (status == fmi2Fatal) inst->state = STATE_FATAL;
    else if (status == fmi2Error) inst->state = STATE_ERROR;
    return status;
}

/* ---- version, instantiation, debug logging ------------------------------------ */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

static char *copy_string(const fmi2CallbackFunctions *cb, const char *s) {
    if (s == NULL) return NULL;
    char *c = (char *)cb->allocateMemory(strlen(s) + 1, 1);
    if (c != NULL) strcpy(c, s);
    return c;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)visible;
    if (functions == NULL || functions->allocateMemory == NULL || functions->freeMemory == NULL) return NULL;
    Instance probe = {.callbacks = *functions, .instanceName = (char *)(instanceName ? instanceName : "?")};
    if (instanceName == NULL || instanceName[0] == '\0') {
        log_error(&probe, "fmi2Instantiate: missing instance name");
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        log_error(&probe, "fmi2Instantiate: this FMU supports Co-Simulation only");
        return NULL;
    }
    if (fmuGUID == NULL || strcmp(fmuGUID, MODEL_GUID) != 0) {
        log_error(&probe, "fmi2Instantiate: GUID %s does not match this binary's %s", fmuGUID ? fmuGUID : "(null)",
                  MODEL_GUID);
        return NULL;
    }
    Instance *inst = (Instance *)functions->allocateMemory(1, sizeof(Instance));
    ModelData *data = (ModelData *)functions->allocateMemory(1, MODEL_DATA_SIZE);
    if (inst == NULL || data == NULL) {
        log_error(&probe, "fmi2Instantiate: out of memory");
        if (inst) functions->freeMemory(inst);
        if (data) functions->freeMemory(data);
        return NULL;
    }
    inst->callbacks = *functions;
    inst->instanceName = copy_string(functions, instanceName);
    inst->resourceLocation = copy_string(functions, fmuResourceLocation);
    inst->loggingOn = loggingOn ? true : false;
    inst->enabledCategories = CATEGORY_ERROR | CATEGORY_WARNING | CATEGORY_EVENTS;
    inst->state = STATE_INSTANTIATED;
    inst->data = data;
    memset(data, 0, MODEL_DATA_SIZE);
    model_set_start_values(data);
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst == NULL) return;
    model_release(inst->data);
    fmi2CallbackFreeMemory freeMemory = inst->callbacks.freeMemory;
    freeMemory(inst->data);
    freeMemory(inst->instanceName);
    if (inst->resourceLocation) freeMemory(inst->resourceLocation);
    freeMemory(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetDebugLogging", ANY_STATE & ~STATE_FATAL)) return fmi2Error;
    inst->loggingOn = loggingOn ? true : false;
    if (nCategories == 0) {
        inst->enabledCategories = CATEGORY_ERROR | CATEGORY_WARNING | CATEGORY_EVENTS;
        return fmi2OK;
    }
    inst->enabledCategories = 0;
    for (size_t i = 0; i < nCategories; i++) {
        unsigned bit = categories[i] ? category_bit(categories[i]) : 0;
        if (bit == 0) {
            log_error(inst, "fmi2SetDebugLogging: unknown log category %s", categories[i] ? categories[i] : "(null)");
            return fmi2Error;
        }
        inst->enabledCategories |= bit;
    }
    return fmi2OK;
}

/* ---- initialization, termination, reset --------------------------------------- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2SetupExperiment", STATE_INSTANTIATED)) return fmi2Error;
    inst->startTime = startTime;
    inst->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2EnterInitializationMode", STATE_INSTANTIATED)) return fmi2Error;
    inst->state = STATE_INITIALIZATION;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2ExitInitializationMode", STATE_INITIALIZATION)) return fmi2Error;
    fmi2Status status = model_exit_initialization(inst->data, inst);
    if (status > fmi2Warning) return after_model(inst, status);
    double ts = model_sample_period(inst->data);
    if (!(ts > 0.0) || !isfinite(ts)) {
        log_error(inst, "fmi2ExitInitializationMode: the model's sample period (%g s) is not positive", ts);
        inst->state = STATE_ERROR;
        return fmi2Error;
    }
    inst->state = STATE_STEP_COMPLETE;
    return status;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2Terminate", STATE_STEP_COMPLETE | STATE_STEP_FAILED)) return fmi2Error;
    fmi2Status status = model_terminate(inst->data, inst);
    if (status > fmi2Warning) return after_model(inst, status);
    inst->state = STATE_TERMINATED;
    return status;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2Reset", ANY_STATE & ~STATE_FATAL)) return fmi2Error;
    model_release(inst->data);
    memset(inst->data, 0, MODEL_DATA_SIZE);
    model_set_start_values(inst->data);
    inst->time = inst->startTime = 0.0;
    inst->state = STATE_INSTANTIATED;
    return fmi2OK;
}

/* ---- get and set by value reference ------------------------------------------- */

/* The variable behind `vr`, if it exists and has the FMI type `type`. */
static const ModelVariable *lookup(Instance *inst, const char *function, fmi2ValueReference vr, VariableType type) {
    if (vr >= MODEL_N_VARIABLES) {
        log_error(inst, "%s: unknown value reference %u", function, (unsigned)vr);
        return NULL;
    }
    const ModelVariable *v = &MODEL_VARIABLES[vr];
    if (v->type != type) {
        log_error(inst, "%s: value reference %u (%s) has another type", function, (unsigned)vr, v->name);
        return NULL;
    }
    return v;
}

/* May `v` be set in the instance's current state? */
static bool settable(Instance *inst, const char *function, const ModelVariable *v) {
    bool ok = (v->causality == CAUSALITY_INPUT) ||
              (v->causality == CAUSALITY_PARAMETER && (inst->state & (STATE_INSTANTIATED | STATE_INITIALIZATION)));
    if (!ok) log_error(inst, "%s: %s cannot be set now (only inputs after initialization; never outputs)", function, v->name);
    return ok;
}

static void *address(Instance *inst, const ModelVariable *v) { return (char *)inst->data + v->offset; }

/* Each fmi2Get/Set below is the same loop: look the variable up, check, copy. */
#define CHECK_ARGS(function, states)                                                   \
    Instance *inst = (Instance *)c;                                                    \
    if (!allowed(inst, function, states)) return fmi2Error;                            \
    if (nvr > 0 && (vr == NULL || value == NULL)) {                                    \
        log_error(inst, "%s: NULL argument", function);                                \
        inst->state = STATE_ERROR;                                                     \
        return fmi2Error;                                                              \
    }

#define FAIL_ON(cond)              \
    if (cond) {                    \
        inst->state = STATE_ERROR; \
        return fmi2Error;          \
    }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    CHECK_ARGS("fmi2GetReal", CAN_GET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2GetReal", vr[i], VAR_REAL);
        FAIL_ON(v == NULL)
        value[i] = v->storage == STORE_FLOAT32 ? (double)*(float *)address(inst, v) : *(double *)address(inst, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    CHECK_ARGS("fmi2GetInteger", CAN_GET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2GetInteger", vr[i], VAR_INTEGER);
        FAIL_ON(v == NULL)
        value[i] = *(int32_t *)address(inst, v);
    }
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    CHECK_ARGS("fmi2GetBoolean", CAN_GET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2GetBoolean", vr[i], VAR_BOOLEAN);
        FAIL_ON(v == NULL)
        value[i] = *(bool *)address(inst, v) ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    CHECK_ARGS("fmi2GetString", CAN_GET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2GetString", vr[i], VAR_STRING);
        FAIL_ON(v == NULL)
        value[i] = (const char *)address(inst, v);
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    CHECK_ARGS("fmi2SetReal", CAN_SET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2SetReal", vr[i], VAR_REAL);
        FAIL_ON(v == NULL || !settable(inst, "fmi2SetReal", v))
        if (v->storage == STORE_FLOAT32) *(float *)address(inst, v) = (float)value[i];
        else *(double *)address(inst, v) = value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    CHECK_ARGS("fmi2SetInteger", CAN_SET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2SetInteger", vr[i], VAR_INTEGER);
        FAIL_ON(v == NULL || !settable(inst, "fmi2SetInteger", v))
        *(int32_t *)address(inst, v) = (int32_t)value[i];
    }
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    CHECK_ARGS("fmi2SetBoolean", CAN_SET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2SetBoolean", vr[i], VAR_BOOLEAN);
        FAIL_ON(v == NULL || !settable(inst, "fmi2SetBoolean", v))
        *(bool *)address(inst, v) = value[i] != fmi2False;
    }
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    CHECK_ARGS("fmi2SetString", CAN_SET)
    for (size_t i = 0; i < nvr; i++) {
        const ModelVariable *v = lookup(inst, "fmi2SetString", vr[i], VAR_STRING);
        FAIL_ON(v == NULL || !settable(inst, "fmi2SetString", v))
        const char *s = value[i] ? value[i] : "";
        if (strlen(s) + 1 > v->capacity) {
            log_error(inst, "fmi2SetString: %s is limited to %u characters", v->name, (unsigned)(v->capacity - 1));
            inst->state = STATE_ERROR;
            return fmi2Error;
        }
        strcpy((char *)address(inst, v), s);
    }
    return fmi2OK;
}

/* ---- stepping --------------------------------------------------------------- */

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2DoStep", STATE_STEP_COMPLETE)) return fmi2Error;
    const double ts = model_sample_period(inst->data);
    /* The master's time may carry rounding from summing steps: accept it within
     * half a sample of ours, and step sizes within 1e-6 of whole samples. */
    if (fabs(currentCommunicationPoint - inst->time) > 0.5 * ts) {
        log_error(inst, "fmi2DoStep: currentCommunicationPoint %.9g s does not continue from %.9g s",
                  currentCommunicationPoint, inst->time);
        inst->state = STATE_ERROR;
        return fmi2Error;
    }
    const double samples = floor(communicationStepSize / ts + 0.5);
    if (!(samples >= 1.0) || samples > 4294967295.0 ||
        fabs(communicationStepSize - samples * ts) > 1e-6 * communicationStepSize) {
        log_error(inst, "fmi2DoStep: communicationStepSize %.9g s is not a whole multiple of the sample period %.9g s",
                  communicationStepSize, ts);
        inst->state = STATE_ERROR;
        return fmi2Error;
    }
    fmi2Status status = model_do_samples(inst->data, (uint32_t)samples, inst);
    if (status == fmi2Discard) {
        inst->state = STATE_STEP_FAILED;
        return status;
    }
    if (status > fmi2Warning) return after_model(inst, status);
    inst->time = currentCommunicationPoint + communicationStepSize;
    return status;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst) log_error(inst, "fmi2CancelStep: steps are synchronous, there is nothing to cancel");
    return fmi2Error;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    (void)s, (void)value;
    Instance *inst = (Instance *)c;
    if (inst) log_error(inst, "fmi2GetStatus: steps are synchronous, there is no pending status");
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetRealStatus", STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED)) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) return fmi2Discard;
    *value = inst->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Instance *inst = (Instance *)c;
    if (!allowed(inst, "fmi2GetBooleanStatus", STATE_STEP_COMPLETE | STATE_STEP_FAILED | STATE_TERMINATED)) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) return fmi2Discard;
    *value = inst->state == STATE_STEP_FAILED ? fmi2True : fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    (void)c, (void)s, (void)value;
    return fmi2Discard;
}

/* ---- not supported (the capability flags in modelDescription.xml say so) ---- */

static fmi2Status unsupported(fmi2Component c, const char *function) {
    Instance *inst = (Instance *)c;
    if (inst) log_error(inst, "%s: not supported by this FMU", function);
    return fmi2Error;
}

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2SetRealInputDerivatives");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    return unsupported(c, "fmi2GetRealOutputDerivatives");
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2GetFMUstate");
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2SetFMUstate");
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    (void)FMUstate;
    return unsupported(c, "fmi2FreeFMUstate");
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    (void)FMUstate, (void)size;
    return unsupported(c, "fmi2SerializedFMUstateSize");
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    (void)FMUstate, (void)serializedState, (void)size;
    return unsupported(c, "fmi2SerializeFMUstate");
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    (void)serializedState, (void)size, (void)FMUstate;
    return unsupported(c, "fmi2DeSerializeFMUstate");
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    return unsupported(c, "fmi2GetDirectionalDerivative");
}
