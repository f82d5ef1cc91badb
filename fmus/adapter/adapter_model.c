/* adapter_model.c - the HardwareAdapter FMU: the runtime's model interface over the rig link.
 *
 * The FMU has the plant's interface (legForce in; sensorAccel, platformAccel
 * out) but no physics: fmi2ExitInitializationMode opens a session with the
 * rig (rig_link.c), each fmi2DoStep sends the leg forces of the step's samples
 * and returns the rig's measurement at the end of the step, fmi2Terminate
 * asks the rig to ramp its drive to zero. Safety on this side: every leg force
 * is clamped to +-forceLimit, and a non-finite force is never sent (the
 * session ends, the rig ramps down).
 *
 * Signals (rig_link.h): a signal the master handles (Ctrl-C, SIGTERM) while
 * the adapter waits for the rig ends fmi2DoStep at once with fmi2Discard (the
 * step is not done; the instance is in "step failed", where fmi2Terminate is
 * allowed and says BYE), and fmi2ExitInitializationMode with fmi2Error (no
 * session is open). The master's own handler then decides what happens.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "adapter_model.h"

/* ---- logging: the link's messages go to the master's logger --------------- */

static void log_from_link(void *context, int level, const char *message)
{
    const struct ModelData *data = (const struct ModelData *)context;
    if (data->rt == NULL) return;
    if (level == MVP_LOG_ERROR) runtime_log(data->rt, fmi2Error, "logStatusError", "%s", message);
    else if (level == MVP_LOG_WARNING) runtime_log(data->rt, fmi2Warning, "logStatusWarning", "%s", message);
    else runtime_log(data->rt, fmi2OK, "logEvents", "%s", message);
}

/* ---- outputs ---------------------------------------------------------------- */

/* The rig's reading (its nSensors accelerometers, then platformAccel; the
 * sensorAccel channels beyond nSensors read 0) and the link's counters. */
static void publish(struct ModelData *data)
{
    const mvp_link *link = &data->link;
    int n = link->channels - MVP_PLATFORM_CHANNELS;
    if (n < 0 || n > MVP_MAX_SENSORS) n = 0;          /* before a session was ever opened: nothing to show */
    memset(data->sensorAccel, 0, sizeof data->sensorAccel);
    memcpy(data->sensorAccel, link->reading, (size_t)n * sizeof *data->sensorAccel);
    memcpy(data->platformAccel, link->reading + n, sizeof data->platformAccel);
    const mvp_link_counters *k = &link->counters;
    data->framesSent = k->frames_sent;
    data->framesReceived = k->frames_received;
    data->framesLost = k->frames_lost;
    data->framesLate = k->frames_late;
    data->framesDuplicated = k->frames_duplicated;
    data->framesReordered = k->frames_reordered;
    data->framesRejected = k->frames_rejected;
    data->samplesMissed = k->samples_missed;
    data->retransmissions = k->retransmissions;
    data->rigStatus = k->rig_status;
}

/* ---- the model interface (model.h) ------------------------------------------ */

void model_set_start_values(ModelData *data)
{
    adapter_set_start_values(data);
    mvp_link_init(&data->link);
}

/* The first parameter that is out of range, described, or NULL. */
static const char *parameter_problem(const struct ModelData *d, char *text, size_t size)
{
    if (d->rigAddress[0] == '\0') return "rigAddress is empty";
    if (d->rigPort < 1 || d->rigPort > 65535)
        return snprintf(text, size, "rigPort = %d is not a UDP port (1..65535)", (int)d->rigPort), text;
    if (d->mode != MVP_MODE_LOCKSTEP && d->mode != MVP_MODE_REALTIME)
        return snprintf(text, size, "mode = %d is neither 0 (lockstep) nor 1 (real time)", (int)d->mode), text;
    if (d->nSensors < MVP_MIN_SENSORS || d->nSensors > MVP_MAX_SENSORS)
        return snprintf(text, size, "nSensors = %d is outside %d..%d (accelerometers of the rig)", (int)d->nSensors,
                        MVP_MIN_SENSORS, MVP_MAX_SENSORS), text;
    struct { const char *name; double value; int zero_allowed; } times[] = {
        {"samplePeriod", d->samplePeriod, 0},     {"connectTimeout", d->connectTimeout, 0},
        {"replyTimeout", d->replyTimeout, 0},     {"retransmitInterval", d->retransmitInterval, 0},
        {"lateTolerance", d->lateTolerance, 1},   {"forceLimit", d->forceLimit, 0}};
    for (size_t i = 0; i < sizeof times / sizeof times[0]; i++) {
        double v = times[i].value;
        if (!isfinite(v) || v < 0 || (v == 0 && !times[i].zero_allowed))
            return snprintf(text, size, "%s = %g must be finite and %s", times[i].name, v,
                            times[i].zero_allowed ? ">= 0" : "> 0"), text;
    }
    if (d->commandLeadSamples < 0 || d->commandLeadSamples > MVP_LINK_CMD_RING / 4)
        return snprintf(text, size, "commandLeadSamples = %d is outside 0..%d", (int)d->commandLeadSamples,
                        MVP_LINK_CMD_RING / 4), text;
    if (d->commandRepeatSamples < 0 || d->commandRepeatSamples > MVP_LINK_CMD_RING / 2)
        return snprintf(text, size, "commandRepeatSamples = %d is outside 0..%d", (int)d->commandRepeatSamples,
                        MVP_LINK_CMD_RING / 2), text;
    int most = MVP_FRAME_MAX_VALUES / MVP_SENSOR_CHANNELS_MIN;     /* (fewer a frame with more accelerometers) */
    if (d->maxSamplesPerFrame < 1 || d->maxSamplesPerFrame > most)
        return snprintf(text, size, "maxSamplesPerFrame = %d is outside 1..%d", (int)d->maxSamplesPerFrame, most), text;
    return NULL;
}

fmi2Status model_exit_initialization(ModelData *data, const Runtime *rt)
{
    char text[256];
    const char *problem = parameter_problem(data, text, sizeof text);
    if (problem != NULL) {
        runtime_log(rt, fmi2Error, "logStatusError", "invalid parameter: %s", problem);
        return fmi2Error;
    }
    mvp_link *link = &data->link;
    mvp_link_settings *s = &link->settings;
    snprintf(s->address, sizeof s->address, "%s", data->rigAddress);
    s->port = data->rigPort;
    s->mode = data->mode;
    s->sample_period = data->samplePeriod;
    s->start_time = 0.0; /* sample indices count from the session's start */
    s->connect_timeout = data->connectTimeout;
    s->reply_timeout = data->replyTimeout;
    s->retransmit_interval = data->retransmitInterval;
    s->late_tolerance = data->lateTolerance;
    s->command_lead_samples = data->commandLeadSamples;
    s->command_repeat_samples = data->commandRepeatSamples;
    s->max_samples_per_frame = data->maxSamplesPerFrame;
    s->n_sensors = data->nSensors;
    link->log = log_from_link;
    link->log_context = data;

    data->rt = rt;
    int rc = mvp_link_open(link);
    if (rc == MVP_LINK_INTERRUPTED) runtime_log(rt, fmi2Error, "logStatusError", "%s", link->error);
    publish(data);
    data->rt = NULL;
    return rc == 0 ? fmi2OK : fmi2Error;
}

double model_sample_period(const ModelData *data) { return data->samplePeriod; }

fmi2Status model_do_samples(ModelData *data, uint32_t samples, const Runtime *rt)
{
    double force[6];
    for (int i = 0; i < 6; i++) {
        double f = data->legForce[i];
        if (!isfinite(f)) {
            runtime_log(rt, fmi2Error, "logStatusError",
                        "legForce[%d] = %g is not finite: nothing is sent, the rig is told to ramp down", i + 1, f);
            mvp_link_abort(&data->link);
            return fmi2Error;
        }
        if (f > data->forceLimit || f < -data->forceLimit) {
            f = f > 0 ? data->forceLimit : -data->forceLimit;
            if (data->forceLimitHits < INT32_MAX) data->forceLimitHits++;
        }
        force[i] = f;
    }
    if (samples > (uint32_t)INT32_MAX) {
        runtime_log(rt, fmi2Error, "logStatusError", "a step of %u samples is too long", (unsigned)samples);
        return fmi2Error;
    }
    data->rt = rt;
    int rc = mvp_link_step(&data->link, force, (int)samples);
    if (rc == MVP_LINK_INTERRUPTED) runtime_log(rt, fmi2Discard, "logStatusWarning", "%s", data->link.error);
    publish(data);
    data->rt = NULL;
    return rc == 0 ? fmi2OK : rc == MVP_LINK_INTERRUPTED ? fmi2Discard : fmi2Error;
}

fmi2Status model_terminate(ModelData *data, const Runtime *rt)
{
    data->rt = rt;
    int rc = mvp_link_close(&data->link);
    publish(data);
    data->rt = NULL;
    return rc == 0 ? fmi2OK : fmi2Warning;
}

void model_release(ModelData *data)
{
    mvp_link_abort(&data->link); /* a session still open (no fmi2Terminate): BYE, best effort */
}
