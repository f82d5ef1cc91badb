/* sweep_model.c - the SweepController FMU: the runtime's model interface over the GALEC block.
 *
 * One sample period of the FMU is one tick of the block (SweepController_dostep). The block's
 * first tick is its configuration (MVP.SweepController): it runs here, at
 * fmi2ExitInitializationMode, and reports the first bad parameter, if any, in
 * block.parameterProblem.
 */
#include "sweep_model.h"

static const char *const DOF_NAMES[6] = {"x", "y", "z", "rx", "ry", "rz"};

static int is_stop(int32_t state) { return state == 6 || state == 7 || state == 11; }

static const char *state_name(int32_t state) {
    switch (state) {
    case 0: return "configured";
    case 1: return "ramping";
    case 2: return "settling at the start frequency";
    case 3: return "sweeping";
    case 4: return "completed";
    case 5: return "completed, with blocks beyond a warning band";
    case 6: return "stopped: the next drive would exceed forceLimit";
    case 7: return "stopped: a measured phasor was not finite";
    case 8: return "disabled: the enable input is low, drive ramped to zero, the sweep held";
    case 11: return "aborted: a block beyond an abort band";
    default: return "unknown";
    }
}

void model_set_start_values(ModelData *data) {
    SweepController_startup(&data->block);
    data->loggedState = data->block.state;
    data->loggedWarnings = 0;
    data->reasonLogged = 0;
}

fmi2Status model_exit_initialization(ModelData *data, const Runtime *rt) {
    SweepControllerState *b = &data->block;
    SweepController_recalibrate(b); /* dependent parameters from the values the master set */
    SweepController_dostep(b);      /* the configuration tick at the start time */
    if (runtime_parameter_problem(rt, b->parameterProblem, CONTROLLER_PROBLEMS, CONTROLLER_N_PROBLEMS) != fmi2OK)
        return fmi2Error;
    data->loggedState = b->state;
    return fmi2OK;
}

double model_sample_period(const ModelData *data) { return (double)data->block.samplePeriod; }

/* Why the drive stopped, in words: the DOF, the error and its band. */
static void log_stop_reason(const SweepControllerState *b, const Runtime *rt) {
    int32_t d = b->worstIndex >= 1 && b->worstIndex <= 6 ? b->worstIndex - 1 : 0;
    if (b->abortReason == 1)
        runtime_log(rt, fmi2Warning, "logStatusWarning",
                    "aborted at %.5g Hz: DOF %s amplitude error %.4g pct is beyond its abort band %.4g pct",
                    (double)b->blockFreq, DOF_NAMES[d], (double)b->ampErrPct[d], (double)b->abortAmpPct[d]);
    else if (b->abortReason == 2)
        runtime_log(rt, fmi2Warning, "logStatusWarning",
                    "aborted at %.5g Hz: DOF %s phase error %.4g deg is beyond its abort band %.4g deg",
                    (double)b->blockFreq, DOF_NAMES[d], (double)b->phaseErrDeg[d], (double)b->abortPhaseDeg[d]);
    else if (b->abortReason == 3)
        runtime_log(rt, fmi2Warning, "logStatusWarning",
                    "stopped at %.5g Hz: the next block's drive would exceed forceLimit %.4g N",
                    (double)b->sweepFreq, (double)b->forceLimit);
    else if (b->abortReason == 4)
        runtime_log(rt, fmi2Warning, "logStatusWarning", "stopped at %.5g Hz: a block's phasor was not finite",
                    (double)b->sweepFreq);
}

fmi2Status model_do_samples(ModelData *data, uint32_t samples, const Runtime *rt) {
    SweepControllerState *b = &data->block;
    for (uint32_t k = 0; k < samples; k++) {
        SweepController_dostep(b);
        if (b->warnings != data->loggedWarnings) {
            if (data->loggedWarnings == 0)   /* the first one; the count is in the output warnings */
                runtime_log(rt, fmi2Warning, "logStatusWarning",
                            "block at %.5g Hz: beyond a warning band (largest amplitude error %.4g pct, DOF %s; "
                            "largest phase error %.4g deg)", (double)b->blockFreq, (double)b->maxAmpErrPct,
                            DOF_NAMES[b->worstIndex >= 1 && b->worstIndex <= 6 ? b->worstIndex - 1 : 0],
                            (double)b->maxPhaseErrDeg);
            data->loggedWarnings = b->warnings;
        }
        if (b->abortReason != 0 && !data->reasonLogged) {
            log_stop_reason(b, rt);
            data->reasonLogged = 1;
        }
        if (b->state != data->loggedState) {
            fmi2Status status = is_stop(b->state) ? fmi2Warning : fmi2OK;
            runtime_log(rt, status, status == fmi2Warning ? "logStatusWarning" : "logEvents",
                        "state %d (%s) at %.5g Hz, %d blocks, %d warnings", (int)b->state, state_name(b->state),
                        (double)b->sweepFreq, (int)b->blocks, (int)b->warnings);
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
