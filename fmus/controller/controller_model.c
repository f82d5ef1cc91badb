/* controller_model.c - the Controller FMU: the runtime's model interface over the GALEC block.
 *
 * One sample period of the FMU is one tick of the block (Controller_dostep).
 * The block's first tick is its configuration (MVP.Controller): it runs here,
 * at fmi2ExitInitializationMode, and reports the first bad parameter, if any,
 * in block.parameterProblem.
 */
#include "controller_model.h"

/* State codes of MVP.Controller (output `state`), for the log. */
static const char *const DOF_NAMES[6] = {"x", "y", "z", "rx", "ry", "rz"};

static int is_stop(int32_t state) { return state == 6 || state == 7 || state == 10 || state == 11; }

static const char *state_name(int32_t state) {
    switch (state) {
    case 0: return "configured";
    case 1: return "ramping";
    case 2: return "settling";
    case 3: return "acquiring";
    case 4: return "converged";
    case 5: return "finished: maxIterations reached";
    case 6: return "stopped: the next drive level would exceed forceLimit";
    case 7: return "stopped: a measurement was not finite, or the accelerometers left do not determine the six DOF";
    case 8: return "disabled: the enable input is low, drive ramped to zero";
    case 9: return "noise check: drive off, measuring the acquisition's floor";
    case 10: return "stopped: the identification failed";
    case 11: return "aborted by a guard";
    default: return "unknown";
    }
}

void model_set_start_values(ModelData *data) {
    Controller_startup(&data->block);
    data->loggedState = data->block.state;
    data->reasonLogged = 0;
    for (int k = 0; k < 12; k++) data->hardLogged[k] = 0;
}

fmi2Status model_exit_initialization(ModelData *data, const Runtime *rt) {
    ControllerState *b = &data->block;
    Controller_recalibrate(b); /* dependent parameters from the values the master set */
    Controller_dostep(b);      /* the configuration tick at the start time */
    if (runtime_parameter_problem(rt, b->parameterProblem, CONTROLLER_PROBLEMS, CONTROLLER_N_PROBLEMS) != fmi2OK)
        return fmi2Error;
    data->loggedState = b->state;
    return fmi2OK;
}

double model_sample_period(const ModelData *data) { return (double)data->block.samplePeriod; }

/* A channel found inconsistent with the others: its number, where it is, the numbers and what was done. */
static void log_sensor_warning(const ControllerState *b, const Runtime *rt) {
    int32_t k = b->suspectChannel >= 1 && b->suspectChannel <= 12 ? b->suspectChannel - 1 : 0;
    const char *action = b->sensorStatus[k] > 1.5f ? "excluded from this window's evaluation on"
                         : b->sensorAction != 1 ? "kept (sensorAction = 0)"
                         : b->identPattern != 0 ? "kept: identification windows only report"
                                                : "kept: the other channels disagree among themselves too (calibrate "
                                                  "the sensors, or raise sensorTolPct to their class), or too few "
                                                  "would be left";
    runtime_log(rt, fmi2Warning, "logStatusWarning",
                "sensor channel %d (at %.4g, %.4g, %.4g m, axis %.4g, %.4g, %.4g) disagrees with the others: "
                "apparent error %.4g pct (sensorTolPct %.4g), residual %.4g x its noise power (limit %.4g); %s",
                (int)(k + 1), (double)b->sensorPosition[k][0], (double)b->sensorPosition[k][1],
                (double)b->sensorPosition[k][2], (double)b->sensorDirection[k][0],
                (double)b->sensorDirection[k][1], (double)b->sensorDirection[k][2],
                (double)b->sensorErrPct[k], (double)b->sensorTolPct, (double)b->sensorScore[k],
                (double)(b->residualLimit * b->residualLimit), action);
}

/* A channel excluded at once (saturated or not finite), and whether the rest still determine the DOF. */
static void log_hard_faults(ModelData *data, const Runtime *rt) {
    const ControllerState *b = &data->block;
    for (int k = 0; k < 12; k++) {
        int fault = b->sensorStatus[k] > 2.5f && b->sensorStatus[k] < 3.5f;
        if (fault && !data->hardLogged[k]) {
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "sensor channel %d read a sample beyond sensorRange %.4g m/s2 or not finite: excluded%s",
                        k + 1, (double)b->sensorRange,
                        b->sensorProblem ? "; the channels left do not determine the six DOF, stopping at the next "
                                           "evaluation" : "");
            data->hardLogged[k] = 1;
        }
    }
}

/* Why the controller stopped, in words: the line, the DOF and the numbers. */
static void log_stop_reason(const ControllerState *b, const Runtime *rt) {
    if (b->state == 10) {
        int32_t i = b->identLine >= 1 && b->identLine <= 8 ? b->identLine : 1;
        if (b->identProblem == 1)
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "identification failed at line %d (%.6g Hz): signal-to-noise ratio %.3g is below identMinSnr %.3g "
                        "(raise identLevel or windowTime, or lower the noise)",
                        (int)i, (double)b->lineFreq[i - 1], (double)b->identSnr[i - 1], (double)b->identMinSnr);
        else
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "identification failed at line %d (%.6g Hz): the responses' condition number %.3g is above "
                        "identMaxCond %.3g (the rig barely responds in some direction at this frequency)",
                        (int)i, (double)b->lineFreq[i - 1], (double)b->identCond[i - 1], (double)b->identMaxCond);
    } else if (b->state == 11) {
        int32_t k = b->worstIndex >= 1 && b->worstIndex <= 48 ? b->worstIndex - 1 : 0;
        if (b->abortReason == 1)
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "aborted: line %d, DOF %s amplitude error %.4g pct is beyond abortErrPct %.4g",
                        (int)(k / 6 + 1), DOF_NAMES[k % 6], (double)b->ampErrPct[k], (double)b->abortErrPct);
        else if (b->abortReason == 2)
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "aborted: the error norm grew again after a step back (%.4g pct at iteration %d); "
                        "the rig does not respond as the controller's model says",
                        (double)b->errorNormPct, (int)b->iteration);
        else
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "aborted: no improvement in %d updates while a line-DOF is beyond warnErrPct %.4g pct "
                        "(error norm %.4g pct)", (int)b->stallIterations, (double)b->warnErrPct,
                        (double)b->errorNormPct);
    }
}

fmi2Status model_do_samples(ModelData *data, uint32_t samples, const Runtime *rt) {
    ControllerState *b = &data->block;
    for (uint32_t k = 0; k < samples; k++) {
        int32_t warnings = b->warnings, sensorWarnings = b->sensorWarnings;
        Controller_dostep(b);
        if (b->sensorWarnings != sensorWarnings) log_sensor_warning(b, rt);
        log_hard_faults(data, rt);
        if (b->warnings != warnings) {
            int32_t w = b->worstIndex >= 1 && b->worstIndex <= 48 ? b->worstIndex - 1 : 0;
            runtime_log(rt, fmi2Warning, "logStatusWarning",
                        "acquisition %d: line %d, DOF %s amplitude error %.4g pct is beyond warnErrPct %.4g",
                        (int)b->acquisitions, (int)(w / 6 + 1), DOF_NAMES[w % 6], (double)b->ampErrPct[w],
                        (double)b->warnErrPct);
        }
        if (b->state != data->loggedState) {
            fmi2Status status = is_stop(b->state) ? fmi2Warning : fmi2OK;
            runtime_log(rt, status, status == fmi2Warning ? "logStatusWarning" : "logEvents",
                        "state %d (%s), iteration %d, acquisitions %d, last max errors %.4g pct and %.4g deg",
                        (int)b->state, state_name(b->state), (int)b->iteration, (int)b->acquisitions,
                        (double)b->maxAmpErrPct, (double)b->maxPhaseErrDeg);
            data->loggedState = b->state;
        }
        /* the reasons are outputs one tick after the stop's first tick */
        if (is_stop(b->state) && b->state >= 10 && !data->reasonLogged && (b->identProblem != 0 || b->abortReason != 0)) {
            log_stop_reason(b, rt);
            data->reasonLogged = 1;
        }
    }
    return fmi2OK;
}

fmi2Status model_terminate(ModelData *data, const Runtime *rt) {
    (void)data, (void)rt;
    return fmi2OK;
}

void model_release(ModelData *data) { (void)data; }
