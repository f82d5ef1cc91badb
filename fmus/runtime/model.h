/* model.h - what a model gives the project's FMI 2.0 Co-Simulation runtime.
 *
 * The runtime (fmi2_runtime.c) implements every fmi2* function once: the FMI
 * state machine, argument checks, logging through the master's callback and
 * get/set of variables by value reference. A model implements only what is
 * declared below. See README.md in this folder for the contract in words.
 *
 * A model is a fixed-sample block: its data (struct ModelData, defined by the
 * model) holds every variable; one call of model_do_samples advances it by
 * whole sample periods. The runtime owns the memory (allocated zeroed through
 * the master's callbacks) and never looks inside it except through the
 * variable table MODEL_VARIABLES.
 */
#ifndef MVP_RUNTIME_MODEL_H
#define MVP_RUNTIME_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "fmi2Functions.h"

/* ---- the variable table ------------------------------------------------- */

/* FMI type of a variable (the fmi2Get/Set family that reaches it). */
typedef enum { VAR_REAL, VAR_INTEGER, VAR_BOOLEAN, VAR_STRING } VariableType;

/* C type of the value inside struct ModelData. */
typedef enum {
    STORE_FLOAT32, /* float    (VAR_REAL; set rounds to single precision) */
    STORE_FLOAT64, /* double   (VAR_REAL) */
    STORE_INT32,   /* int32_t  (VAR_INTEGER) */
    STORE_BOOL,    /* bool     (VAR_BOOLEAN) */
    STORE_CHARS    /* char[capacity], NUL-terminated (VAR_STRING) */
} StorageType;

/* Who may set a variable, and when (FMI 2.0 Co-Simulation rules):
 * parameters (variability "fixed") before fmi2ExitInitializationMode,
 * inputs at any time before fmi2Terminate; outputs and locals never. */
typedef enum { CAUSALITY_PARAMETER, CAUSALITY_INPUT, CAUSALITY_OUTPUT, CAUSALITY_LOCAL } Causality;

typedef struct {
    const char *name;      /* the FMI name, e.g. "legForce[3]" (for log messages) */
    VariableType type;
    StorageType storage;
    Causality causality;
    size_t offset;         /* byte offset of the value in struct ModelData */
    size_t capacity;       /* STORE_CHARS: bytes available including the NUL; else 0 */
} ModelVariable;

/* The value reference of a variable is its index in MODEL_VARIABLES
 * (modelDescription.xml must agree: it is generated from the same table). */
extern const ModelVariable MODEL_VARIABLES[];
extern const size_t MODEL_N_VARIABLES;

/* ---- identity ------------------------------------------------------------- */

extern const char MODEL_GUID[];     /* the guid attribute of modelDescription.xml */
extern const size_t MODEL_DATA_SIZE; /* sizeof(struct ModelData) */

typedef struct ModelData ModelData; /* defined by the model */

/* ---- services of the runtime to the model ----------------------------------- */

typedef struct Runtime Runtime; /* one FMU instance, as the model sees it */

/* Log a message through the master's logger. category is one of
 * "logStatusError", "logStatusWarning", "logEvents" (declared in every
 * modelDescription.xml); errors are always passed on, the others only when the
 * master enabled debug logging for that category. printf-style format. */
void runtime_log(const Runtime *rt, fmi2Status status, const char *category, const char *format, ...);

/* A model's parameter check at fmi2ExitInitializationMode: fmi2OK for code 0, else the problem's
 * text (texts[code - 1] of the n the model has, "unknown parameter problem" beyond them) logged as
 * "invalid parameter <text>" and fmi2Error. */
fmi2Status runtime_parameter_problem(const Runtime *rt, int32_t code, const char *const *texts, size_t n);

const char *runtime_instance_name(const Runtime *rt);
const char *runtime_resource_location(const Runtime *rt); /* may be NULL */

/* ---- what the model implements ------------------------------------------------ */

/* Set every variable to its start value (at fmi2Instantiate and fmi2Reset;
 * the data is zeroed before the first call). */
void model_set_start_values(ModelData *data);

/* Called by fmi2ExitInitializationMode, after the master set parameters and
 * inputs. Check the parameters; on a bad one, log a message that names it
 * (category "logStatusError") and return fmi2Error. Otherwise bring the model
 * to the start time (e.g. run its tick at the start time) and return fmi2OK. */
fmi2Status model_exit_initialization(ModelData *data, const Runtime *rt);

/* The fixed sample period (s, > 0) once initialized: fmi2DoStep accepts
 * communication steps of whole multiples of it. */
double model_sample_period(const ModelData *data);

/* Advance by `samples` (>= 1) sample periods, inputs held at their current
 * values. Return fmi2OK, fmi2Warning, fmi2Discard (the step did not
 * complete: the master may stop), fmi2Error or fmi2Fatal. */
fmi2Status model_do_samples(ModelData *data, uint32_t samples, const Runtime *rt);

/* fmi2Terminate: end of the simulation (close files, tell a rig to stop). */
fmi2Status model_terminate(ModelData *data, const Runtime *rt);

/* Release resources the model acquired (sockets, files), at fmi2Reset and
 * fmi2FreeInstance; the runtime frees the data itself. May be called twice. */
void model_release(ModelData *data);

#endif /* MVP_RUNTIME_MODEL_H */
