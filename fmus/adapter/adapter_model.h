/* adapter_model.h - the HardwareAdapter FMU's data: every FMI variable, then the rig link.
 *
 * The FMI variables (their value references, start values, units) are listed
 * once, in python/mvp/adapter_export.py, which generates both
 * modelDescription.xml and the runtime's variable table
 * (adapter_interface.c) from that list. The field names here are the FMI names.
 */
#ifndef MVP_ADAPTER_MODEL_H
#define MVP_ADAPTER_MODEL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "model.h"
#include "rig_link.h"

#define ADAPTER_ADDRESS_CAPACITY 256

struct ModelData {
    /* input: the plant's */
    double legForce[6];              /* N, actuator force of leg i, positive extending */

    /* outputs: the plant's, as the rig measured them at the end of the step */
    double sensorAccel[MVP_MAX_SENSORS];   /* m/s2, the accelerometers 1..nSensors; 0 beyond */
    double platformAccel[6];         /* m/s2 (x, y, z), rad/s2 (rx, ry, rz) */

    /* outputs: the link's counters (PROTOCOL.md) and the adapter's force limit */
    int32_t framesSent;
    int32_t framesReceived;
    int32_t framesLost;
    int32_t framesLate;
    int32_t framesDuplicated;
    int32_t framesReordered;
    int32_t framesRejected;
    int32_t samplesMissed;
    int32_t retransmissions;
    int32_t forceLimitHits;          /* leg-force values clamped to +-forceLimit */
    int32_t rigStatus;               /* status bits of the rig's SENSOR frames of the last step, OR-ed */

    /* parameters: the connection and the safety limit */
    char rigAddress[ADAPTER_ADDRESS_CAPACITY];
    int32_t rigPort;
    int32_t mode;                    /* 0 lockstep, 1 real time */
    double samplePeriod;             /* s, must be the rig's */
    double connectTimeout;           /* s */
    double replyTimeout;             /* s */
    double retransmitInterval;       /* s */
    double lateTolerance;            /* s */
    int32_t commandLeadSamples;
    int32_t commandRepeatSamples;
    int32_t maxSamplesPerFrame;
    double forceLimit;               /* N */
    int32_t nSensors;                /* the rig's accelerometers, MVP_MIN_SENSORS..MVP_MAX_SENSORS */

    /* not FMI variables */
    mvp_link link;                   /* the session with the rig */
    const Runtime *rt;               /* for the link's log messages; set while a call runs */
};

/* Generated into adapter_interface.c from the variable list: the start values. */
void adapter_set_start_values(struct ModelData *data);

#endif
