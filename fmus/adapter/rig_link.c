/* rig_link.c - the adapter's side of a protocol session with the rig (PROTOCOL.md).
 *
 * Read top-down: helpers (logging, sending, receiving with sequence-number
 * bookkeeping), then the handshake, the lockstep step, the real-time step and
 * the end of a session.
 */
#define _POSIX_C_SOURCE 200809L

#include "rig_link.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* ---- helpers ------------------------------------------------------------- */

/* The smaller of two times (fmin without libm: the FMU links nothing but libc). */
static double earlier(double a, double b) { return a < b ? a : b; }

/* Log a message; an error's text is also kept in link->error. */
static void note(mvp_link *link, int level, const char *format, ...)
{
    char message[512];
    va_list args;
    va_start(args, format);
    vsnprintf(message, sizeof message, format, args);
    va_end(args);
    if (level == MVP_LOG_ERROR) snprintf(link->error, sizeof link->error, "%s", message);
    if (link->log) link->log(link->log_context, level, message);
}

/* Why the rig refused, in words, with what differs (`rig`: the rig's configuration vector, REFUSE's values). */
static void refuse_text(const mvp_link *link, unsigned reason, const double *rig, char *text, size_t size)
{
    const mvp_link_settings *s = &link->settings;
    switch (reason) {
    case MVP_REFUSE_SAMPLE_PERIOD:
        snprintf(text, size, "its sample period differs from samplePeriod (the rig's %.9g s, samplePeriod = %.9g s)",
                 rig[MVP_CONFIG_SAMPLE_PERIOD], s->sample_period);
        return;
    case MVP_REFUSE_CHANNELS:
        if (rig[MVP_CONFIG_SENSOR_CHANNELS] != link->channels) {
            snprintf(text, size, "its channel counts differ: the rig has %g accelerometers (%g sensor channels), "
                     "the adapter's nSensors = %d (%d sensor channels); set nSensors = %g",
                     rig[MVP_CONFIG_SENSOR_CHANNELS] - MVP_PLATFORM_CHANNELS, rig[MVP_CONFIG_SENSOR_CHANNELS],
                     s->n_sensors, link->channels, rig[MVP_CONFIG_SENSOR_CHANNELS] - MVP_PLATFORM_CHANNELS);
            return;
        }
        snprintf(text, size, "its channel counts differ: the rig has %g command channels, the adapter %d",
                 rig[MVP_CONFIG_COMMAND_CHANNELS], MVP_COMMAND_CHANNELS);
        return;
    case MVP_REFUSE_MODE:
        snprintf(text, size, "it does not run in the requested mode (the rig's mode %g, the adapter's mode = %d)",
                 rig[MVP_CONFIG_MODE], s->mode);
        return;
    case MVP_REFUSE_BUSY: snprintf(text, size, "it is busy with another session"); return;
    case MVP_REFUSE_CONFIG: snprintf(text, size, "the configuration is invalid"); return;
    default: snprintf(text, size, "unknown reason %u", reason); return;
    }
}

static const char *farewell_text(unsigned reason)
{
    switch (reason) {
    case MVP_FAREWELL_BYE: return "after our BYE";
    case MVP_FAREWELL_WATCHDOG: return "its watchdog fired (no command in time) and it ramped the drive to zero";
    case MVP_FAREWELL_RIG_ERROR: return "the rig stopped (error or shutdown) and ramped the drive to zero";
    case MVP_FAREWELL_UNKNOWN_SESSION: return "the rig does not know this session";
    default: return "unknown reason";
    }
}

static uint32_t new_session_id(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint32_t id = (uint32_t)ts.tv_nsec ^ ((uint32_t)ts.tv_sec << 7) ^ ((uint32_t)getpid() << 16);
    id ^= id >> 13;
    id *= 0x9E3779B1u;
    return id ? id : 1u;
}

/* Encode the frame built in link->frame (kind, status, first, n, c, values)
 * into link->sent with the next sequence number, and send it. */
static void send_built_frame(mvp_link *link)
{
    link->frame.session = link->session;
    link->frame.sequence = link->tx_sequence++;
    if (mvp_frame_encode(&link->frame, link->sent, sizeof link->sent, &link->sent_len) != MVP_FRAME_OK) {
        link->sent_len = 0; /* cannot happen: the callers respect the limits */
        return;
    }
    mvp_udp_send(&link->udp, link->sent, link->sent_len);
    link->counters.frames_sent++;
}

static void resend(mvp_link *link)
{
    if (link->sent_len == 0) return;
    mvp_udp_send(&link->udp, link->sent, link->sent_len);
    link->counters.frames_sent++;
    link->counters.retransmissions++;
}

static void build(mvp_link *link, uint8_t kind, int64_t first, uint16_t n, uint16_t c)
{
    link->frame.kind = kind;
    link->frame.status = 0;
    link->frame.first_sample = first;
    link->frame.sample_count = n;
    link->frame.channel_count = c;
}

/* Classify the sequence number of a valid frame of the rig:
 * 0 new (in order or filling a gap), 1 duplicate, and count losses. */
static int track_sequence(mvp_link *link, uint32_t seq)
{
    mvp_link_counters *k = &link->counters;
    if (!link->rx_started) {
        link->rx_started = 1;
        link->rx_highest = seq;
        link->rx_window = 1;
        return 0;
    }
    if (seq > link->rx_highest) {
        uint64_t shift = (uint64_t)(seq - link->rx_highest);
        /* bits pushed out of the window that were never seen are lost frames */
        for (uint64_t i = 0; i < shift && i < MVP_LINK_SEQ_WINDOW; i++) {
            int bit = MVP_LINK_SEQ_WINDOW - 1 - (int)i;
            uint32_t number = link->rx_highest - (uint32_t)bit;
            if (number <= link->rx_highest && !((link->rx_window >> bit) & 1u)) k->frames_lost++;
        }
        if (shift > MVP_LINK_SEQ_WINDOW) k->frames_lost += (int)(shift - MVP_LINK_SEQ_WINDOW);
        link->rx_window = shift >= MVP_LINK_SEQ_WINDOW ? 1u : (link->rx_window << shift) | 1u;
        link->rx_highest = seq;
        return 0;
    }
    uint32_t age = link->rx_highest - seq;
    if (age >= MVP_LINK_SEQ_WINDOW) { /* too old to tell; already counted lost */
        k->frames_reordered++;
        return 0;
    }
    if ((link->rx_window >> age) & 1u) {
        k->frames_duplicated++;
        return 1;
    }
    link->rx_window |= (uint64_t)1 << age;
    k->frames_reordered++;
    return 0;
}

/* Sequence numbers below the highest, inside the window, never seen: lost. */
static int unseen_in_window(const mvp_link *link)
{
    int unseen = 0;
    for (uint32_t age = 1; age < MVP_LINK_SEQ_WINDOW && age <= link->rx_highest; age++)
        if (!((link->rx_window >> age) & 1u)) unseen++;
    return unseen;
}

/* Wait at most timeout_s for the next valid, new frame of this session into
 * link->frame. Returns 1 (a frame), 0 (timeout), -1 (socket error) or
 * MVP_LINK_INTERRUPTED (a handled signal arrived).
 * Invalid and foreign frames are counted and skipped; duplicates are counted
 * and skipped. */
static int receive(mvp_link *link, double timeout_s)
{
    double deadline = mvp_monotonic_s() + timeout_s;
    for (int attempt = 0; attempt < 1000000; attempt++) {
        double left = deadline - mvp_monotonic_s();
        if (left <= 0 && attempt > 0) return 0; /* a flood of bad datagrams does not extend the wait */
        if (left < 0) left = 0;
        char err[256];
        long len = mvp_udp_receive(&link->udp, link->datagram, sizeof link->datagram, left, err, sizeof err);
        if (len == MVP_UDP_INTERRUPTED) return MVP_LINK_INTERRUPTED;
        if (len < 0) {
            note(link, MVP_LOG_ERROR, "rig link: %s", err);
            return -1;
        }
        if (len == 0) return 0;
        mvp_frame_result r = mvp_frame_decode(link->datagram, (size_t)len, &link->frame);
        if (r != MVP_FRAME_OK || link->frame.session != link->session) {
            link->counters.frames_rejected++;
            if (link->counters.frames_rejected <= 3)
                note(link, MVP_LOG_INFO, "rig link: rejected a datagram of %ld bytes: %s", len,
                     r != MVP_FRAME_OK ? mvp_frame_result_text(r) : "another session");
            continue;
        }
        if (track_sequence(link, link->frame.sequence) == 1) continue;
        link->counters.frames_received++;
        return 1;
    }
    return 0;
}

/* The reason of an interrupted wait, kept in link->error (logged by the caller, which knows
 * whether the master treats it as an error). */
static int interrupted(mvp_link *link, const char *waiting_for)
{
    snprintf(link->error, sizeof link->error, "interrupted by a signal while waiting for %s", waiting_for);
    return MVP_LINK_INTERRUPTED;
}

void mvp_link_init(mvp_link *link)
{
    link->open = 0;
    link->channels = 0;
    link->udp.fd = -1;
    link->udp.port_unreachable = 0;
    link->error[0] = '\0';
}

void mvp_link_abort(mvp_link *link)
{
    if (link->open) {
        build(link, MVP_KIND_BYE, 0, 0, 0);
        send_built_frame(link); /* best effort: the rig ramps down on BYE or by its watchdog */
    }
    link->open = 0;
    mvp_udp_close(&link->udp);
}

/* ---- handshake ----------------------------------------------------------- */

static int check_welcome(mvp_link *link, const double *rig)
{
    const mvp_link_settings *s = &link->settings;
    if (fabs(rig[MVP_CONFIG_SAMPLE_PERIOD] - s->sample_period) > 1e-9 * s->sample_period) {
        note(link, MVP_LOG_ERROR, "rig sample period %.9g s differs from samplePeriod %.9g s", rig[MVP_CONFIG_SAMPLE_PERIOD],
             s->sample_period);
        return -1;
    }
    if (rig[MVP_CONFIG_COMMAND_CHANNELS] != MVP_COMMAND_CHANNELS || rig[MVP_CONFIG_SENSOR_CHANNELS] != link->channels ||
        link->frame.channel_count != MVP_CONFIG_VALUES + link->channels) {
        note(link, MVP_LOG_ERROR, "rig has %g command and %g sensor channels (%g accelerometers), "
             "the adapter %d and %d (nSensors = %d)", rig[MVP_CONFIG_COMMAND_CHANNELS], rig[MVP_CONFIG_SENSOR_CHANNELS],
             rig[MVP_CONFIG_SENSOR_CHANNELS] - MVP_PLATFORM_CHANNELS, MVP_COMMAND_CHANNELS, link->channels,
             s->n_sensors);
        return -1;
    }
    if (rig[MVP_CONFIG_MODE] != s->mode) {
        note(link, MVP_LOG_ERROR, "rig runs in mode %g, the adapter's mode is %d", rig[MVP_CONFIG_MODE], s->mode);
        return -1;
    }
    double rig_max = rig[MVP_CONFIG_MAX_SAMPLES_PER_FRAME];
    link->rig_max_samples = rig_max >= 1 && rig_max <= MVP_FRAME_MAX_SAMPLES ? (int)rig_max : 1;
    link->rig_watchdog_s = rig[MVP_CONFIG_WATCHDOG_TIMEOUT];
    link->rig_ramp_down_s = rig[MVP_CONFIG_RAMP_DOWN_TIME];
    return 0;
}

int mvp_link_open(mvp_link *link)
{
    mvp_link_settings *s = &link->settings;
    char err[256];
    memset(&link->counters, 0, sizeof link->counters);
    link->error[0] = '\0';
    link->open = 0;
    link->rx_started = 0;
    link->next_sample = 0;
    link->rx_newest = -1;
    link->cmd_first = -1;
    link->sent_len = 0;
    link->channels = MVP_SENSOR_CHANNELS(s->n_sensors);
    memset(link->reading, 0, sizeof link->reading);
    for (int i = 0; i < MVP_LINK_RX_RING; i++) link->rx_index[i] = -1;
    if (mvp_udp_open(&link->udp, s->address, s->port, err, sizeof err) != 0) {
        note(link, MVP_LOG_ERROR, "rig link: %s", err);
        return -1;
    }
    link->session = new_session_id();
    link->tx_sequence = 0;

    build(link, MVP_KIND_HELLO, 0, 1, MVP_CONFIG_VALUES);
    double *config = link->frame.values;
    memset(config, 0, MVP_CONFIG_VALUES * sizeof *config);
    config[MVP_CONFIG_SAMPLE_PERIOD] = s->sample_period;
    config[MVP_CONFIG_COMMAND_CHANNELS] = MVP_COMMAND_CHANNELS;
    config[MVP_CONFIG_SENSOR_CHANNELS] = link->channels;
    config[MVP_CONFIG_MODE] = s->mode;
    config[MVP_CONFIG_MAX_SAMPLES_PER_FRAME] = s->max_samples_per_frame;
    config[MVP_CONFIG_START_TIME] = s->start_time;
    send_built_frame(link);

    double start = mvp_monotonic_s(), next_resend = start + s->retransmit_interval;
    for (;;) {
        double now = mvp_monotonic_s();
        if (now - start >= s->connect_timeout) {
            note(link, MVP_LOG_ERROR, "no answer from the rig at %s:%d within connectTimeout = %g s (%d HELLOs sent)%s",
                 s->address, s->port, s->connect_timeout, link->counters.frames_sent,
                 link->udp.port_unreachable ? "; nothing listens on that port" : "");
            mvp_udp_close(&link->udp);
            return -1;
        }
        double until = earlier(next_resend, start + s->connect_timeout);
        int got = receive(link, until - now);
        if (got == MVP_LINK_INTERRUPTED) {
            link->open = 1;           /* the rig may have accepted: one BYE ends a session it opened */
            mvp_link_abort(link);
            return interrupted(link, "the rig's answer to the handshake (one BYE sent, best effort)");
        }
        if (got < 0) {
            mvp_udp_close(&link->udp);
            return -1;
        }
        if (got == 0) {
            if (mvp_monotonic_s() >= next_resend) {
                resend(link);
                next_resend += s->retransmit_interval;
            }
            continue;
        }
        if (link->frame.kind == MVP_KIND_REFUSE) {
            char why[384];
            refuse_text(link, link->frame.status, link->frame.values, why, sizeof why);
            note(link, MVP_LOG_ERROR, "the rig at %s:%d refused the session: %s", s->address, s->port, why);
            mvp_udp_close(&link->udp);
            return -1;
        }
        if (link->frame.kind != MVP_KIND_WELCOME) {
            link->counters.frames_rejected++;
            continue;
        }
        if (check_welcome(link, link->frame.values) != 0) {
            link->open = 1;
            mvp_link_abort(link);
            return -1;
        }
        memcpy(link->reading, link->frame.values + MVP_CONFIG_VALUES, (size_t)link->channels * sizeof *link->reading);
        link->open = 1;
        note(link, MVP_LOG_INFO, "session %08x with the rig at %s:%d: %s, Ts = %g s, rig watchdog %g s, ramp-down %g s",
             (unsigned)link->session, s->address, s->port, s->mode == MVP_MODE_LOCKSTEP ? "lockstep" : "real time",
             s->sample_period, link->rig_watchdog_s, link->rig_ramp_down_s);
        return 0;
    }
}

/* ---- lockstep: one COMMAND frame, one SENSOR answer ---------------------- */

static int lockstep_exchange(mvp_link *link, const double force[MVP_COMMAND_CHANNELS], int n)
{
    const mvp_link_settings *s = &link->settings;
    int64_t first = link->next_sample;
    build(link, MVP_KIND_COMMAND, first, (uint16_t)n, MVP_COMMAND_CHANNELS);
    for (int i = 0; i < n; i++) memcpy(link->frame.values + i * MVP_COMMAND_CHANNELS, force,
                                       MVP_COMMAND_CHANNELS * sizeof *force);
    send_built_frame(link);

    double start = mvp_monotonic_s(), next_resend = start + s->retransmit_interval;
    for (;;) {
        double now = mvp_monotonic_s();
        if (now - start >= s->reply_timeout) {
            note(link, MVP_LOG_ERROR, "no sensor samples from the rig at %s:%d for samples %lld..%lld within replyTimeout = %g s "
                          "(%d retransmissions in all)%s", s->address, s->port, (long long)first,
                 (long long)(first + n - 1), s->reply_timeout, link->counters.retransmissions,
                 link->udp.port_unreachable ? "; nothing listens on that port any more" : "");
            return -1;
        }
        int got = receive(link, earlier(next_resend, start + s->reply_timeout) - now);
        if (got == MVP_LINK_INTERRUPTED) return interrupted(link, "the rig's sensor samples (the step is not done)");
        if (got < 0) return -1;
        if (got == 0) {
            if (mvp_monotonic_s() >= next_resend) {
                resend(link);
                next_resend += s->retransmit_interval;
            }
            continue;
        }
        mvp_frame *f = &link->frame;
        if (f->kind == MVP_KIND_FAREWELL) {
            note(link, MVP_LOG_ERROR, "the rig ended the session: %s", farewell_text(f->status));
            return -1;
        }
        if (f->kind != MVP_KIND_SENSOR || f->channel_count != link->channels) {
            if (f->kind != MVP_KIND_WELCOME) link->counters.frames_rejected++;
            continue;
        }
        if (f->first_sample == first && f->sample_count == n) {
            memcpy(link->reading, f->values + (size_t)(n - 1) * link->channels,
                   (size_t)link->channels * sizeof *link->reading);
            link->counters.rig_status = f->status;
            link->next_sample += n;
            return 0;
        }
        if (f->first_sample + f->sample_count <= first) link->counters.frames_late++;
        else link->counters.frames_rejected++;
    }
}

/* ---- real time: stamped commands out, buffered samples in ---------------- */

static void send_realtime_commands(mvp_link *link, const double force[MVP_COMMAND_CHANNELS], int n)
{
    const mvp_link_settings *s = &link->settings;
    int64_t stamp = link->next_sample + s->command_lead_samples;
    if (link->cmd_first < 0) link->cmd_first = stamp;
    for (int i = 0; i < n; i++)
        memcpy(link->cmd_values[(stamp + i) & (MVP_LINK_CMD_RING - 1)], force, MVP_COMMAND_CHANNELS * sizeof *force);
    int64_t end = stamp + n;                           /* one past the last sample stamped */
    int64_t total = n + s->command_repeat_samples;     /* new samples plus repeats */
    if (total > end - link->cmd_first) total = end - link->cmd_first;
    if (total > MVP_LINK_CMD_RING) total = MVP_LINK_CMD_RING;
    int per_frame = s->max_samples_per_frame;
    if (per_frame > MVP_FRAME_MAX_VALUES / MVP_COMMAND_CHANNELS) per_frame = MVP_FRAME_MAX_VALUES / MVP_COMMAND_CHANNELS;
    for (int64_t first = end - total; first < end; first += per_frame) {
        int count = (int)(end - first < per_frame ? end - first : per_frame);
        build(link, MVP_KIND_COMMAND, first, (uint16_t)count, MVP_COMMAND_CHANNELS);
        for (int i = 0; i < count; i++)
            memcpy(link->frame.values + i * MVP_COMMAND_CHANNELS, link->cmd_values[(first + i) & (MVP_LINK_CMD_RING - 1)],
                   MVP_COMMAND_CHANNELS * sizeof(double));
        send_built_frame(link);
    }
}

static int have_sample(const mvp_link *link, int64_t j)
{
    return link->rx_index[j & (MVP_LINK_RX_RING - 1)] == j;
}

/* Keep the first copy of each sample of a SENSOR frame the adapter can still use. */
static void store_sensor_frame(mvp_link *link)
{
    const mvp_frame *f = &link->frame;
    int64_t last = f->first_sample + f->sample_count - 1;
    if (f->channel_count != link->channels) {          /* not this session's sensor samples */
        link->counters.frames_rejected++;
        return;
    }
    link->counters.rig_status |= f->status;
    if (last < link->next_sample) {
        link->counters.frames_late++;
        return;
    }
    if (last > link->rx_newest) link->rx_newest = last;
    for (int i = 0; i < f->sample_count; i++) {
        int64_t j = f->first_sample + i;
        if (j < link->next_sample || j >= link->next_sample + MVP_LINK_RX_RING || have_sample(link, j)) continue;
        int slot = (int)(j & (MVP_LINK_RX_RING - 1));
        link->rx_index[slot] = j;
        memcpy(link->rx_values[slot], f->values + (size_t)i * link->channels,
               (size_t)link->channels * sizeof link->rx_values[slot][0]);
    }
}

static int realtime_step(mvp_link *link, const double force[MVP_COMMAND_CHANNELS], int n)
{
    const mvp_link_settings *s = &link->settings;
    send_realtime_commands(link, force, n);
    link->counters.rig_status = 0; /* the bits of this step's frames, OR-ed */
    int64_t first = link->next_sample, last = first + n - 1;
    double start = mvp_monotonic_s(), give_up_at = -1.0, next_resend = start + s->retransmit_interval;
    for (;;) {
        int complete = 1;
        for (int64_t j = first; j <= last && complete; j++) complete = have_sample(link, j);
        if (complete) break;
        double now = mvp_monotonic_s();
        /* the rig's clock starts at the first COMMAND it receives: until its first SENSOR frame
         * arrives, a lost command would leave both sides waiting, so it is sent again */
        if (link->rx_newest < 0 && now >= next_resend) {
            resend(link);
            next_resend = now + s->retransmit_interval;
        }
        if (link->rx_newest > last && give_up_at < 0) give_up_at = now + s->late_tolerance;
        if (give_up_at >= 0 && now >= give_up_at) break;      /* the rig has moved on: hold the missing */
        if (now - start >= s->reply_timeout) {
            note(link, MVP_LOG_ERROR, "no sensor samples from the rig at %s:%d for samples %lld..%lld within replyTimeout = %g s%s",
                 s->address, s->port, (long long)first, (long long)last, s->reply_timeout,
                 link->udp.port_unreachable ? "; nothing listens on that port any more" : "");
            return -1;
        }
        double until = start + s->reply_timeout;
        if (give_up_at >= 0 && give_up_at < until) until = give_up_at;
        if (link->rx_newest < 0 && next_resend < until) until = next_resend;
        int got = receive(link, until - now);
        if (got == MVP_LINK_INTERRUPTED) return interrupted(link, "the rig's sensor samples (the step is not done)");
        if (got < 0) return -1;
        if (got == 0) continue;
        if (link->frame.kind == MVP_KIND_FAREWELL) {
            note(link, MVP_LOG_ERROR, "the rig ended the session: %s", farewell_text(link->frame.status));
            return -1;
        }
        if (link->frame.kind == MVP_KIND_SENSOR) store_sensor_frame(link);
        else if (link->frame.kind != MVP_KIND_WELCOME) link->counters.frames_rejected++;
    }
    for (int64_t j = first; j <= last; j++) {
        if (have_sample(link, j))
            memcpy(link->reading, link->rx_values[j & (MVP_LINK_RX_RING - 1)],
                   (size_t)link->channels * sizeof *link->reading);
        else link->counters.samples_missed++;   /* hold the previous sample's value */
    }
    link->next_sample = last + 1;
    return 0;
}

/* ---- public -------------------------------------------------------------- */

int mvp_link_step(mvp_link *link, const double force[MVP_COMMAND_CHANNELS], int samples)
{
    if (!link->open) {
        note(link, MVP_LOG_ERROR, "rig link: no session (the connection failed or was closed)");
        return -1;
    }
    /* Long steps go in chunks: lockstep one frame each (at most the smaller of
     * both sides' frame sizes, and what the answer's sensor frame holds), real
     * time at most a quarter of the command ring. */
    int realtime = link->settings.mode == MVP_MODE_REALTIME;
    int per_chunk = realtime ? MVP_LINK_CMD_RING / 4 : link->settings.max_samples_per_frame;
    if (!realtime && per_chunk > link->rig_max_samples) per_chunk = link->rig_max_samples;
    int fits = MVP_FRAME_MAX_VALUES / link->channels;
    if (!realtime && per_chunk > fits) per_chunk = fits;
    int rc = 0;
    for (int done = 0; done < samples && rc == 0;) {
        int n = samples - done < per_chunk ? samples - done : per_chunk;
        rc = realtime ? realtime_step(link, force, n) : lockstep_exchange(link, force, n);
        done += n;
    }
    if (rc == MVP_LINK_FAILED) mvp_link_abort(link);   /* interrupted: open, for mvp_link_close's BYE */
    return rc;
}

int mvp_link_close(mvp_link *link)
{
    if (!link->open) {
        mvp_udp_close(&link->udp);
        return 0;
    }
    const mvp_link_settings *s = &link->settings;
    build(link, MVP_KIND_BYE, 0, 0, 0);
    send_built_frame(link);
    double timeout = s->reply_timeout + link->rig_ramp_down_s;
    double start = mvp_monotonic_s(), next_resend = start + s->retransmit_interval;
    int confirmed = 0;
    while (!confirmed) {
        double now = mvp_monotonic_s();
        if (now - start >= timeout) break;
        int got = receive(link, earlier(next_resend, start + timeout) - now);
        if (got == MVP_LINK_INTERRUPTED) continue;       /* the goodbye is the clean-up: bounded, not cut short */
        if (got < 0) break;
        if (got == 0) {
            if (mvp_monotonic_s() >= next_resend) {
                resend(link);
                next_resend += s->retransmit_interval;
            }
            continue;
        }
        if (link->frame.kind == MVP_KIND_FAREWELL) confirmed = 1;
        else if (link->frame.kind == MVP_KIND_SENSOR) store_sensor_frame(link);
    }
    link->counters.frames_lost += unseen_in_window(link);
    link->rx_window = ~(uint64_t)0;
    mvp_link_counters *k = &link->counters;
    note(link, confirmed ? MVP_LOG_INFO : MVP_LOG_WARNING, "session %08x %s: frames sent %d, received %d, lost %d, late %d, duplicated %d, reordered %d, "
                           "rejected %d; samples missed %d; retransmissions %d",
         (unsigned)link->session, confirmed ? "ended, the rig's drive is at zero" : "ended without the rig's FAREWELL",
         k->frames_sent, k->frames_received, k->frames_lost, k->frames_late, k->frames_duplicated,
         k->frames_reordered, k->frames_rejected, k->samples_missed, k->retransmissions);
    link->open = 0;
    mvp_udp_close(&link->udp);
    return confirmed ? 0 : -1;
}
