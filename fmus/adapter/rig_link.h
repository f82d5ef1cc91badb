/* rig_link.h - the adapter's side of a protocol session with the rig (PROTOCOL.md).
 *
 * mvp_link_open   handshake (HELLO / WELCOME), gives the rig's first reading;
 * mvp_link_step   one co-simulation step: the commands of n samples out, the
 *                 sensor samples of those samples back (lockstep or real time);
 * mvp_link_close  BYE, wait for the rig's FAREWELL (its drive is then at zero).
 *
 * No FMI here: the adapter model (adapter_model.c) calls these. Every wait is
 * bounded by a timeout; an error leaves a message in link->error.
 *
 * Signals. A signal the process handles (the master's Ctrl-C or SIGTERM) ends
 * the wait of mvp_link_open and mvp_link_step at once with
 * MVP_LINK_INTERRUPTED (the reason in link->error), so that the master's
 * handler runs then, not after the rig's reply or the timeout. An interrupted
 * step leaves the session open, for mvp_link_close to say BYE; the goodbye
 * itself is not cut short by a signal (it is bounded by its timeout).
 */
#ifndef MVP_RIG_LINK_H
#define MVP_RIG_LINK_H

#include <stdint.h>

#include "frame.h"
#include "udp.h"

#define MVP_LINK_RX_RING 8192        /* sensor samples buffered (real time), a power of 2 */
#define MVP_LINK_CMD_RING 4096       /* commands kept for repeats (real time), a power of 2 */
#define MVP_LINK_SEQ_WINDOW 64       /* sequence numbers tracked for duplicates and losses */

/* What the caller sets before mvp_link_open (from the FMU's parameters). */
typedef struct {
    char address[256];               /* rig's IPv4 address or host name */
    int port;                        /* rig's UDP port */
    int mode;                        /* enum mvp_mode */
    double sample_period;            /* s, Ts */
    double start_time;               /* s, t0 of sample 0 */
    double connect_timeout;          /* s, handshake */
    double reply_timeout;            /* s, longest wait for one step's samples */
    double retransmit_interval;      /* s, resend an unanswered HELLO, COMMAND (lockstep) or BYE */
    double late_tolerance;           /* s, real time: wait after the rig has moved past missing samples */
    int command_lead_samples;        /* real time: stamp commands this many samples ahead */
    int command_repeat_samples;      /* real time: repeat this many earlier commands in each frame */
    int max_samples_per_frame;       /* most samples the adapter puts in one COMMAND frame */
    int n_sensors;                   /* the rig's accelerometers (MVP_MIN_SENSORS..MVP_MAX_SENSORS): a sensor
                                        sample has MVP_SENSOR_CHANNELS(n_sensors) channels */
} mvp_link_settings;

/* Counters (FMU outputs). Frames are the rig's frames of this session. */
typedef struct {
    int frames_sent;
    int frames_received;             /* valid frames of this session */
    int frames_lost;                 /* sequence numbers not seen 64 frames after they were due */
    int frames_late;                 /* frames carrying only samples the adapter no longer needed */
    int frames_duplicated;           /* a sequence number seen before */
    int frames_reordered;            /* older than the newest sequence number seen */
    int frames_rejected;             /* invalid, of another session, or unexpected */
    int samples_missed;              /* real time: samples never received in time (value held) */
    int retransmissions;             /* frames sent again for want of an answer */
    int rig_status;                  /* status bits of the SENSOR frames received in the last step, OR-ed */
} mvp_link_counters;

/* What mvp_link_open and mvp_link_step return. */
enum { MVP_LINK_OK = 0, MVP_LINK_FAILED = -1, MVP_LINK_INTERRUPTED = -2 };

/* Log levels of the link's messages. */
enum mvp_log_level { MVP_LOG_INFO = 0, MVP_LOG_WARNING = 1, MVP_LOG_ERROR = 2 };
typedef void (*mvp_link_logger)(void *context, int level, const char *message);

typedef struct {
    mvp_link_settings settings;
    mvp_link_counters counters;
    mvp_link_logger log;             /* may be NULL */
    void *log_context;
    char error[512];                 /* why the last call failed */

    /* session state */
    mvp_udp udp;
    int open;                        /* a session is established */
    uint32_t session;
    uint32_t tx_sequence;
    int64_t next_sample;             /* the next sample the adapter steps over */
    int rig_max_samples;             /* from WELCOME */
    double rig_watchdog_s, rig_ramp_down_s;
    int channels;                    /* of a sensor sample: MVP_SENSOR_CHANNELS(settings.n_sensors) */
    double reading[MVP_SENSOR_CHANNELS_MAX];  /* the latest sensor sample (of next_sample - 1), `channels` values:
                                                 the accelerometers, then the platform accelerations */

    /* received sequence numbers */
    int rx_started;
    uint32_t rx_highest;
    uint64_t rx_window;              /* bit i: rx_highest - i seen */

    /* real time: received sensor samples and sent commands, by sample index */
    int64_t rx_index[MVP_LINK_RX_RING];
    double rx_values[MVP_LINK_RX_RING][MVP_SENSOR_CHANNELS_MAX];
    int64_t rx_newest;               /* newest sample index received */
    int64_t cmd_first;               /* first sample a command was stamped for (-1: none yet) */
    double cmd_values[MVP_LINK_CMD_RING][MVP_COMMAND_CHANNELS];

    /* buffers */
    mvp_frame frame;                 /* the last frame received, or the one being built */
    uint8_t datagram[MVP_FRAME_MAX_BYTES + 64];   /* received */
    uint8_t sent[MVP_FRAME_MAX_BYTES];            /* the last frame sent, for retransmission */
    size_t sent_len;
} mvp_link;

/* Connect and shake hands. On success (0) link->reading holds the rig's
 * reading at t0. On failure (-1) link->error says why; nothing stays open.
 * Interrupted by a signal (MVP_LINK_INTERRUPTED): one BYE for the session,
 * best effort (a rig whose WELCOME is still on its way ends it), and nothing
 * stays open. */
int mvp_link_open(mvp_link *link);

/* Make a link that owns nothing (call before anything else, e.g. on zeroed memory). */
void mvp_link_init(mvp_link *link);

/* Hold force[0..5] (N, already limited) over the next `samples` samples.
 * On success (0) link->reading holds the sensor sample at the end of the
 * last one. On failure (-1) the session is closed with a best-effort BYE.
 * Interrupted by a signal (MVP_LINK_INTERRUPTED) the step is not done and the
 * session stays open: mvp_link_close then ends it. */
int mvp_link_step(mvp_link *link, const double force[MVP_COMMAND_CHANNELS], int samples);

/* End the session: BYE until FAREWELL or the reply timeout plus the rig's
 * ramp-down time (signals do not shorten that wait). Returns 0 when the
 * rig confirmed (its drive is at zero), -1 otherwise (it will still ramp down
 * by its watchdog). Safe to call on a closed link. */
int mvp_link_close(mvp_link *link);

/* End the session at once after an error: one BYE, best effort, no waiting.
 * Safe to call on a closed link. */
void mvp_link_abort(mvp_link *link);

#endif
