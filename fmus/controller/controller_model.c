/* controller_model.c - the Controller FMU: the runtime's model interface over the GALEC block.
 *
 * One sample period of the FMU is one tick of the block (Controller_dostep).
 * The block's first tick is its configuration (MVP.Controller): it runs here,
 * at fmi2ExitInitializationMode, and reports the first bad parameter, if any,
 * in block.parameterProblem.
 */
#include "controller_model.h"

/* State codes of MVP.Controller (output `state`), for the log. */
static const char *state_name(int32_t state) {
    switch (state) {
    case 0: return "configured";
    case 1: return "ramping";
    case 2: return "settling";
    case 3: return "acquiring";
    case 4: return "converged";
    case 5: return "finished: maxIterations reached";
    case 6: return "stopped: the next drive level would exceed forceLimit";
    case 7: return "stopped: a measurement was not finite";
    case 8: return "disabled: the enable input is low, drive ramped to zero";
    default: return "unknown";
    }
}

void model_set_start_values(ModelData *data) {
    Controller_startup(&data->block);
    data->loggedState = data->block.state;
}

fmi2Status model_exit_initialization(ModelData *data, const Runtime *rt) {
    ControllerState *b = &data->block;
    Controller_recalibrate(b); /* dependent parameters from the values the master set */
    Controller_dostep(b);      /* the configuration tick at the start time */
    if (b->parameterProblem != 0) {
        int32_t code = b->parameterProblem;
        const char *text = (code >= 1 && (size_t)code <= CONTROLLER_N_PROBLEMS) ? CONTROLLER_PROBLEMS[code - 1]
                                                                                : "unknown parameter problem";
        runtime_log(rt, fmi2Error, "logStatusError", "invalid parameter %s", text);
        return fmi2Error;
    }
    data->loggedState = b->state;
    return fmi2OK;
}

double model_sample_period(const ModelData *data) { return (double)data->block.samplePeriod; }

fmi2Status model_do_samples(ModelData *data, uint32_t samples, const Runtime *rt) {
    ControllerState *b = &data->block;
    for (uint32_t k = 0; k < samples; k++) {
        Controller_dostep(b);
        if (b->state != data->loggedState) {
            fmi2Status status = (b->state == 6 || b->state == 7) ? fmi2Warning : fmi2OK;   /* the stops */
            runtime_log(rt, status, status == fmi2Warning ? "logStatusWarning" : "logEvents",
                        "state %d (%s), iteration %d, acquisitions %d, last max errors %.4g pct and %.4g deg",
                        (int)b->state, state_name(b->state), (int)b->iteration, (int)b->acquisitions,
                        (double)b->maxAmpErrPct, (double)b->maxPhaseErrDeg);
            data->loggedState = b->state;
        }
    }
    return fmi2OK;
}

fmi2Status model_terminate(ModelData *data, const Runtime *rt) {
    (void)data, (void)rt;
    return fmi2OK;
}

void model_release(ModelData *data) { (void)data; }
