/* rig_emulator.c - the rig emulator: a plant FMU behind the MVP6 protocol
 * (fmus/adapter/PROTOCOL.md), fast enough to serve 10 kHz in real time. The
 * project's one rig emulator, in lockstep and in real time.
 *
 * Handshake, lockstep and real-time sessions, SENSOR frames of about a
 * millisecond with repeats, a late command holds the previous one, the
 * watchdog, BYE and stopping ramp the drive down (raised cosine), counters and
 * injected faults (latency, jitter, loss, duplication, reordering, corruption)
 * in the stats file, the drive log, and the real-time clock's lateness
 * histogram (the stats file's "timing"). The faults are drawn per datagram
 * from the seed, the direction and the datagram's index (rng_for_datagram), so
 * the same seed gives the same datagrams the same faults, whatever the timing.
 *
 * It is started by `python -m mvp rig` (python/mvp/rig/__main__.py), which
 * checks the options and the plant's interface, binds the UDP socket,
 * resolves the plant's binary and the value references of its variables and
 * parameters, and then replaces itself with this program (exec), handing over
 * the socket: the options below are that internal interface (README.md), not
 * a user interface. This program initialises the plant once with the
 * parameters before it listens (refusing them with the plant's reason) and
 * reads the plant's nSensors then.
 *
 * Read top-down: settings and logging, counters, the clock and the random
 * generator, the faulty link, the plant FMU, the session (handshake,
 * lockstep, real time, ramp-down), the stats file, the main loop.
 */
#define _GNU_SOURCE

#include <arpa/inet.h>
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <ftw.h>
#include <math.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <time.h>
#include <unistd.h>

#include "frame.h"
#include "lateness.h"

#define ERROR_PREFIX "mvp.rig: error: "
#define HISTORY_SAMPLES 4096            /* SENSOR samples kept for repeats */
#define MAX_COMMAND_LEAD_S 10.0         /* commands may be stamped at most this far ahead (rig s) */
#define PARENT_CHECK_NS 50000000LL      /* look at the parent process every 50 ms */
#define MAX_PARAMS 512
#define ENDED_KEPT 256

/* ---- settings (from the command line of python/mvp/rig/__main__.py) ------ */

typedef struct {
    int fd;                              /* the bound UDP socket, inherited */
    int port;                            /* its port, for the ready file */
    const char *host;                    /* its address, for the log */
    const char *ready_file, *stats_file, *label, *library, *guid, *resource_uri;
    const char *remove_dir;              /* the plant's extracted binary: removed at exit */
    const char *drive_log;               /* .npz of every applied drive sample, written at exit */
    int mode;                            /* MVP_MODE_* */
    double sample_period, realtime_factor, watchdog, ramp_down, tolerance;
    int has_tolerance;
    int sensor_frame_samples, sensor_repeat_frames, max_samples_per_frame;
    int sessions;                        /* 0: no limit */
    double idle_timeout, max_runtime;    /* s; may be infinite */
    long parent_pid;                     /* 0: none */
    int rt_priority;                     /* SCHED_FIFO priority (MVP_RT_PRIORITY), 0: the normal policy */
    double latency, jitter, loss, duplicate, reorder, reorder_delay, corrupt;
    unsigned long long seed;
    unsigned int force_vr[MVP_COMMAND_CHANNELS], reading_vr[MVP_SENSOR_CHANNELS_MAX];
    unsigned int sensor_vr[MVP_MAX_SENSORS], platform_vr[MVP_PLATFORM_CHANNELS];
    int n_sensor_vrs;                    /* sensorAccel[1..n] the plant has (--sensor-vr) */
    char n_sensors_type;                 /* the plant's nSensors: 'i' Integer, 'r' Real, 0 none (then 6) */
    unsigned int n_sensors_vr;
    const char *given_parameters;        /* "name=value, ..." for the refusal message */
    int channels;                        /* of a reading: the plant's nSensors accelerometers, then platformAccel */
    int n_sensors;                       /* channels - MVP_PLATFORM_CHANNELS, read from the initialised plant */
    int frame_samples;                   /* most samples in one SENSOR frame: max_samples_per_frame, or fewer
                                            when so many samples of `channels` values do not fit a frame */
    int n_params;
    unsigned int param_vr[MAX_PARAMS];
    char param_type[MAX_PARAMS];         /* 'r' Real, 'i' Integer, 'b' Boolean */
    double param_value[MAX_PARAMS];
} settings_t;

static settings_t S;

static void say(const char *format, ...)
{
    char line[2048];
    va_list args;
    va_start(args, format);
    vsnprintf(line, sizeof line, format, args);
    va_end(args);
    fprintf(stderr, "mvp.rig: %s\n", line);
    fflush(stderr);
}

static void fail(const char *format, ...)
{
    char line[2048];
    va_list args;
    va_start(args, format);
    vsnprintf(line, sizeof line, format, args);
    va_end(args);
    fprintf(stderr, ERROR_PREFIX "%s\n", line);
    fflush(stderr);
    exit(2);
}

/* ---- counters (the stats file's names) ------------------------------------ */

#define RIG_COUNTERS(X)                                                                      \
    X(frames_received) X(frames_sent) X(frames_rejected)                                     \
    X(frames_rejected_too_short) X(frames_rejected_bad_magic) X(frames_rejected_bad_version) \
    X(frames_rejected_bad_kind) X(frames_rejected_too_large) X(frames_rejected_bad_length)   \
    X(frames_rejected_bad_checksum) X(frames_rejected_bad_shape) X(frames_rejected_not_finite) \
    X(frames_unknown_session) X(frames_unexpected) X(sessions_started)                      \
    X(hello_refused_sample_period) X(hello_refused_channels) X(hello_refused_mode)           \
    X(hello_refused_busy) X(hello_refused_config) X(plant_errors) X(samples_stepped)         \
    X(commands_applied) X(commands_repeated) X(commands_out_of_order) X(command_frames_late)  \
    X(samples_command_late) X(blocks_overrun) X(watchdog_trips)                              \
    X(sessions_ended_bye) X(sessions_ended_watchdog) X(sessions_ended_rig_error)             \
    X(sessions_ended_unknown_session)

#define FAULT_COUNTERS(X)                                                                    \
    X(sent) X(received) X(send_failed) X(dropped_in) X(dropped_out) X(duplicated_in)        \
    X(duplicated_out) X(reordered_in) X(reordered_out) X(corrupted_in) X(corrupted_out)      \
    X(corrupted_in_bit_flip) X(corrupted_in_truncate) X(corrupted_in_version)                \
    X(corrupted_in_checksum) X(corrupted_in_magic) X(corrupted_in_shape) X(corrupted_in_nan) \
    X(corrupted_out_bit_flip) X(corrupted_out_truncate) X(corrupted_out_version)             \
    X(corrupted_out_checksum) X(corrupted_out_magic) X(corrupted_out_shape) X(corrupted_out_nan)

#define AS_ENUM(name) C_##name,
#define AS_NAME(name) #name,
enum { RIG_COUNTERS(AS_ENUM) N_RIG_COUNTERS };
enum { FAULT_COUNTERS(AS_ENUM) N_FAULT_COUNTERS };
static const char *RIG_NAMES[] = {RIG_COUNTERS(AS_NAME)};
static const char *FAULT_NAMES[] = {FAULT_COUNTERS(AS_NAME)};
static int64_t rig_count[N_RIG_COUNTERS], fault_count[N_FAULT_COUNTERS];
static int64_t max_block_lag_us = -1;     /* -1: no real-time block yet (the key is then absent) */

/* the rig clock's lateness: how late each real-time block ran after its due time */
static int64_t block_histogram[MVP_LATENESS_BINS], blocks_run, blocks_late, worst_block_lag_ns;

/* ---- clock and random numbers -------------------------------------------- */

static int64_t now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

static uint64_t rng_state[4];

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static void rng_seed(uint64_t seed)
{
    for (int i = 0; i < 4; i++) rng_state[i] = splitmix64(&seed);
}

static uint64_t rng_next(void)   /* xoshiro256** */
{
    uint64_t *s = rng_state;
    uint64_t r = s[1] * 5;
    r = ((r << 7) | (r >> 57)) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = (s[3] << 45) | (s[3] >> 19);
    return r;
}

static double rng_unit(void) { return (double)(rng_next() >> 11) * (1.0 / 9007199254740992.0); }
static unsigned rng_below(unsigned n) { return n ? (unsigned)(rng_unit() * n) % n : 0; }

/* The faults of one datagram come from a generator of its own, seeded from (seed, direction, index):
 * the k-th datagram received (or sent) meets the same faults for the same seed, however the two
 * directions interleave in time and however many draws an earlier datagram took. */
static uint64_t datagrams_drawn[2];        /* [0] incoming, [1] outgoing */

static void rng_for_datagram(int out)
{
    uint64_t x = S.seed;
    uint64_t key = splitmix64(&x) ^ (2 * datagrams_drawn[out] + (uint64_t)out);
    datagrams_drawn[out]++;
    rng_seed(key);
}

/* ---- the faulty link: the socket, with seeded faults both ways ------------- */

typedef struct {
    int64_t due;
    uint64_t order;
    struct sockaddr_in addr;
    size_t len;
    uint8_t data[];
} dgram;

typedef struct {
    dgram **items;
    size_t count, capacity;
} queue;

static queue outgoing, incoming;
static uint64_t order_counter;

static int earlier_dgram(const dgram *a, const dgram *b)
{
    return a->due < b->due || (a->due == b->due && a->order < b->order);
}

static void queue_push(queue *q, dgram *d)
{
    if (q->count == q->capacity) {
        size_t cap = q->capacity ? 2 * q->capacity : 64;
        dgram **items = realloc(q->items, cap * sizeof *items);
        if (!items) {                                /* out of memory: as a lost datagram */
            free(d);
            return;
        }
        q->items = items;
        q->capacity = cap;
    }
    size_t i = q->count++;
    while (i > 0) {
        size_t parent = (i - 1) / 2;
        if (!earlier_dgram(d, q->items[parent])) break;
        q->items[i] = q->items[parent];
        i = parent;
    }
    q->items[i] = d;
}

static dgram *queue_pop(queue *q)
{
    if (!q->count) return NULL;
    dgram *top = q->items[0], *last = q->items[--q->count];
    size_t i = 0;
    for (;;) {
        size_t child = 2 * i + 1;
        if (child >= q->count) break;
        if (child + 1 < q->count && earlier_dgram(q->items[child + 1], q->items[child])) child++;
        if (!earlier_dgram(q->items[child], last)) break;
        q->items[i] = q->items[child];
        i = child;
    }
    if (q->count) q->items[i] = last;
    return top;
}

static int faults_any(void)
{
    return S.latency > 0 || S.jitter > 0 || S.loss > 0 || S.duplicate > 0 || S.reorder > 0 || S.corrupt > 0;
}

static void recrc(uint8_t *b, size_t len)
{
    uint32_t crc = mvp_crc32(b, len - 4);
    for (int i = 0; i < 4; i++) b[len - 4 + i] = (uint8_t)(crc >> (8 * i));
}

/* an invalid variant of the datagram d (in place; may shorten it); how: 0 bit_flip, 1 truncate,
 * 2 version, 3 checksum, 4 magic, 5 shape (another kind, correct checksum), 6 nan (correct checksum);
 * a datagram too short to be a frame is only bit-flipped or truncated */
static void corrupt_dgram(dgram *d, int how)
{
    uint8_t *b = d->data;
    if (d->len < MVP_FRAME_OVERHEAD_BYTES) {
        if (d->len == 0) return;
        how = how == 1 ? 1 : 0;
    }
    static const uint8_t wrong_kind[8] = {MVP_KIND_COMMAND, MVP_KIND_SENSOR, MVP_KIND_COMMAND, MVP_KIND_SENSOR,
                                          MVP_KIND_SENSOR, MVP_KIND_COMMAND, MVP_KIND_COMMAND, MVP_KIND_SENSOR};
    switch (how) {
    case 0: b[rng_below((unsigned)d->len)] ^= (uint8_t)(1u << rng_below(8)); return;
    case 1: d->len = rng_below((unsigned)d->len); return;
    case 2: b[4] = (uint8_t)(MVP_FRAME_VERSION + 1 + rng_below(250)); recrc(b, d->len); return;
    case 3: b[d->len - 1 - rng_below(4)] ^= (uint8_t)(1 + rng_below(255)); return;
    case 4: b[rng_below(4)] ^= (uint8_t)(1 + rng_below(255)); recrc(b, d->len); return;
    case 5: b[5] = b[5] < 8 ? wrong_kind[b[5]] : MVP_KIND_COMMAND; recrc(b, d->len); return;
    default: {
        unsigned n = b[24] | (b[25] << 8), c = b[26] | (b[27] << 8);
        if ((size_t)n * c == 0 || d->len < MVP_FRAME_OVERHEAD_BYTES + 8 * (size_t)n * c) {
            corrupt_dgram(d, 3);
            return;
        }
        double nan = NAN;
        memcpy(b + MVP_FRAME_HEADER_BYTES + 8 * rng_below(n * c), &nan, 8);   /* little-endian host */
        recrc(b, d->len);
    }
    }
}

static dgram *new_dgram(const uint8_t *data, size_t len, const struct sockaddr_in *addr, int64_t due)
{
    dgram *d = malloc(sizeof *d + len);
    if (!d) return NULL;
    d->due = due;
    d->order = ++order_counter;
    d->addr = *addr;
    d->len = len;
    memcpy(d->data, data, len);
    return d;
}

/* faults on one datagram (out: 1 outgoing, 0 incoming), then into the queue */
static void schedule(queue *q, const uint8_t *data, size_t len, const struct sockaddr_in *addr, int out)
{
    int64_t now = now_ns();
    rng_for_datagram(out);
    if (S.loss > 0 && rng_unit() < S.loss) {
        fault_count[out ? C_dropped_out : C_dropped_in]++;
        return;
    }
    int copies = 1;
    if (S.duplicate > 0 && rng_unit() < S.duplicate) {
        fault_count[out ? C_duplicated_out : C_duplicated_in]++;
        copies = 2;
    }
    dgram *proto = new_dgram(data, len, addr, 0);
    if (!proto) return;
    if (S.corrupt > 0 && rng_unit() < S.corrupt) {
        int how = (int)rng_below(7);
        fault_count[out ? C_corrupted_out : C_corrupted_in]++;
        fault_count[(out ? C_corrupted_out_bit_flip : C_corrupted_in_bit_flip) + how]++;
        corrupt_dgram(proto, how);
    }
    for (int i = 0; i < copies; i++) {
        double delay = S.latency + (S.jitter > 0 ? rng_unit() * S.jitter : 0.0);
        if (S.reorder > 0 && rng_unit() < S.reorder) {
            fault_count[out ? C_reordered_out : C_reordered_in]++;
            delay += S.reorder_delay;
        }
        dgram *d = i == 0 ? proto : new_dgram(proto->data, proto->len, addr, 0);
        if (!d) continue;
        d->due = now + (int64_t)(delay * 1e9);
        d->order = ++order_counter;
        queue_push(q, d);
    }
}

static void send_now(const uint8_t *data, size_t len, const struct sockaddr_in *addr)
{
    ssize_t r = sendto(S.fd, data, len, 0, (const struct sockaddr *)addr, sizeof *addr);
    if (r < 0) fault_count[C_send_failed]++;
}

static void flush_due(int64_t now)
{
    while (outgoing.count && outgoing.items[0]->due <= now) {
        dgram *d = queue_pop(&outgoing);
        send_now(d->data, d->len, &d->addr);
        free(d);
    }
}

static void link_send(const uint8_t *data, size_t len, const struct sockaddr_in *addr)
{
    fault_count[C_sent]++;
    if (!faults_any()) {
        send_now(data, len, addr);
        return;
    }
    schedule(&outgoing, data, len, addr, 1);
    flush_due(now_ns());
}

static uint8_t rx_buffer[65536];

static void drain_socket(void)
{
    for (int i = 0; i < 10000; i++) {
        struct sockaddr_in from;
        socklen_t fromlen = sizeof from;
        ssize_t got = recvfrom(S.fd, rx_buffer, sizeof rx_buffer, MSG_DONTWAIT, (struct sockaddr *)&from, &fromlen);
        if (got < 0) {
            if (errno == ECONNREFUSED || errno == EINTR) continue;   /* ICMP of an earlier send */
            return;                                                  /* EAGAIN: drained */
        }
        fault_count[C_received]++;
        if (faults_any()) {
            schedule(&incoming, rx_buffer, (size_t)got, &from, 0);
        } else {
            dgram *d = new_dgram(rx_buffer, (size_t)got, &from, 0);
            if (d) queue_push(&incoming, d);
        }
    }
}

static volatile sig_atomic_t stop_signal;

/* The next incoming datagram that is due, or NULL at `deadline` (or on a signal);
 * sends the outgoing ones as they fall due meanwhile. The caller frees it. */
static dgram *link_receive(int64_t deadline)
{
    for (;;) {
        int64_t now = now_ns();
        flush_due(now);
        if (incoming.count && incoming.items[0]->due <= now) return queue_pop(&incoming);
        int64_t wake = deadline;
        if (outgoing.count && outgoing.items[0]->due < wake) wake = outgoing.items[0]->due;
        if (incoming.count && incoming.items[0]->due < wake) wake = incoming.items[0]->due;
        if (now >= deadline && wake >= deadline) return NULL;
        if (stop_signal) return NULL;
        int64_t wait = wake - now;
        if (wait < 0) wait = 0;
        struct timespec ts = {(time_t)(wait / 1000000000), (long)(wait % 1000000000)};
        struct pollfd pfd = {S.fd, POLLIN, 0};
        int ready = ppoll(&pfd, 1, &ts, NULL);
        if (ready > 0) drain_socket();
        else if (ready < 0 && errno == EINTR && stop_signal) return NULL;
    }
}

static void flush_all(double timeout_s)
{
    int64_t end = now_ns() + (int64_t)(timeout_s * 1e9);
    while (outgoing.count && now_ns() < end) {
        flush_due(now_ns());
        if (outgoing.count) {
            int64_t wait = outgoing.items[0]->due - now_ns();
            if (wait > 10000000) wait = 10000000;
            if (wait > 0) {
                struct timespec ts = {0, (long)wait};
                nanosleep(&ts, NULL);
            }
        }
    }
}

/* ---- the plant FMU -------------------------------------------------------- */

typedef void (*fmi2_logger)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    fmi2_logger logger;
    void *(*allocate)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(void *, int);
    void *environment;
} fmi2_callbacks;

static struct {
    void *lib;
    void *(*instantiate)(const char *, int, const char *, const char *, const fmi2_callbacks *, int, int);
    int (*setup_experiment)(void *, int, double, double, int, double);
    int (*enter_init)(void *);
    int (*exit_init)(void *);
    int (*set_real)(void *, const unsigned int *, size_t, const double *);
    int (*set_integer)(void *, const unsigned int *, size_t, const int *);
    int (*set_boolean)(void *, const unsigned int *, size_t, const int *);
    int (*get_real)(void *, const unsigned int *, size_t, double *);
    int (*get_integer)(void *, const unsigned int *, size_t, int *);
    int (*do_step)(void *, double, double, int);
    int (*terminate)(void *);
    void (*free_instance)(void *);
    void *component;
    int failed;
    double start_time;
    char messages[5][512];              /* what it logged at Warning or worse, last 5 */
    int n_messages;
    char error[2048];                   /* the last failure, with the plant's messages */
} P;

static const char *STATUS_NAMES[] = {"OK", "Warning", "Discard", "Error", "Fatal", "Pending"};

static void plant_logger(void *env, const char *name, int status, const char *category, const char *message, ...)
{
    (void)env, (void)name, (void)category;
    if (status == 0 || !message) return;
    char text[512];
    va_list args;
    va_start(args, message);
    vsnprintf(text, sizeof text, message, args);
    va_end(args);
    if (P.n_messages == 5) {
        memmove(P.messages[0], P.messages[1], 4 * sizeof P.messages[0]);
        P.n_messages = 4;
    }
    snprintf(P.messages[P.n_messages++], sizeof P.messages[0], "%s", text);
}

static void *plant_calloc(size_t n, size_t size) { return calloc(n, size); }
static void plant_free(void *p) { free(p); }
static const fmi2_callbacks CALLBACKS = {plant_logger, plant_calloc, plant_free, NULL, NULL};

/* status > 1: record the failure (as Instance.check words it) and return -1 */
static int plant_check(int status, const char *call, double t, int timed)
{
    if (status <= 1) return 0;
    if (status >= 3) P.failed = 1;
    int n = snprintf(P.error, sizeof P.error, "rigPlant: %s returned %s", call,
                     status < 6 ? STATUS_NAMES[status] : "?");
    if (timed && n > 0 && (size_t)n < sizeof P.error) n += snprintf(P.error + n, sizeof P.error - n, " at t = %.6f s", t);
    for (int i = 0; i < P.n_messages && n > 0 && (size_t)n < sizeof P.error; i++)
        n += snprintf(P.error + n, sizeof P.error - n, "%s%s", i ? "; " : ": ", P.messages[i]);
    return -1;
}

static void *need_symbol(const char *name)
{
    void *f = dlsym(P.lib, name);
    if (!f) fail("argument --plant: %s has no %s", S.label, name);
    return f;
}

static void plant_load(void)
{
    P.lib = dlopen(S.library, RTLD_NOW | RTLD_LOCAL);
    if (!P.lib) fail("argument --plant: cannot load the binary of %s (%s)", S.label, dlerror());
    P.instantiate = need_symbol("fmi2Instantiate");
    P.setup_experiment = need_symbol("fmi2SetupExperiment");
    P.enter_init = need_symbol("fmi2EnterInitializationMode");
    P.exit_init = need_symbol("fmi2ExitInitializationMode");
    P.set_real = need_symbol("fmi2SetReal");
    P.set_integer = need_symbol("fmi2SetInteger");
    P.set_boolean = need_symbol("fmi2SetBoolean");
    P.get_real = need_symbol("fmi2GetReal");
    P.get_integer = need_symbol("fmi2GetInteger");
    P.do_step = need_symbol("fmi2DoStep");
    P.terminate = need_symbol("fmi2Terminate");
    P.free_instance = need_symbol("fmi2FreeInstance");
}

static void plant_stop(void)
{
    if (!P.component) return;
    if (!P.failed) P.terminate(P.component);
    P.free_instance(P.component);
    P.component = NULL;
}

/* a fresh instance, initialised with the parameters at start_time, and its reading (unless NULL);
 * 0 or -1 (P.error) */
static int plant_start(double start_time, double reading[MVP_SENSOR_CHANNELS_MAX])
{
    plant_stop();
    P.failed = 0;
    P.n_messages = 0;
    P.start_time = start_time;
    P.component = P.instantiate("rigPlant", 1, S.guid, S.resource_uri, &CALLBACKS, 0, 0);
    if (!P.component) {
        plant_check(3, "fmi2Instantiate", 0, 0);
        return -1;
    }
    if (plant_check(P.setup_experiment(P.component, S.has_tolerance, S.tolerance, start_time, 0, 0.0),
                    "fmi2SetupExperiment", 0, 0) ||
        plant_check(P.enter_init(P.component), "fmi2EnterInitializationMode", 0, 0))
        goto failed;
    for (int i = 0; i < S.n_params; i++) {
        unsigned int vr = S.param_vr[i];
        int st, v = (int)S.param_value[i];
        if (S.param_type[i] == 'r') st = P.set_real(P.component, &vr, 1, &S.param_value[i]);
        else if (S.param_type[i] == 'i') st = P.set_integer(P.component, &vr, 1, &v);
        else st = P.set_boolean(P.component, &vr, 1, &v);
        if (plant_check(st, "setting the start values", 0, 0)) goto failed;
    }
    if (plant_check(P.exit_init(P.component), "fmi2ExitInitializationMode", 0, 0)) goto failed;
    if (reading && plant_check(P.get_real(P.component, S.reading_vr, (size_t)S.channels, reading), "fmi2GetReal", 0, 0))
        goto failed;
    return 0;
failed:
    plant_stop();
    return -1;
}

/* hold force over sample j; the reading at its end. 0 or -1 (P.error) */
static int plant_step(int64_t j, const double force[MVP_COMMAND_CHANNELS], double reading[MVP_SENSOR_CHANNELS_MAX])
{
    double t = P.start_time + (double)j * S.sample_period;
    if (plant_check(P.set_real(P.component, S.force_vr, MVP_COMMAND_CHANNELS, force), "fmi2SetReal", t, 1)) return -1;
    if (plant_check(P.do_step(P.component, t, S.sample_period, 1), "fmi2DoStep", t, 1)) return -1;
    if (plant_check(P.get_real(P.component, S.reading_vr, (size_t)S.channels, reading), "fmi2GetReal", t, 1))
        return -1;
    return 0;
}

/* the file name of the plant (for messages) */
static const char *plant_name(void)
{
    const char *slash = strrchr(S.label, '/');
    return slash ? slash + 1 : S.label;
}

/* The reading's channels, from the plant just initialised: its nSensors accelerometers (6 without
 * an nSensors), then platformAccel; refuses a count out of range or one the plant lacks outputs for. */
static void plant_channels(void)
{
    double n = MVP_MIN_SENSORS;
    if (S.n_sensors_type) {
        unsigned int vr = S.n_sensors_vr;
        int st, value = 0;
        if (S.n_sensors_type == 'i') st = P.get_integer(P.component, &vr, 1, &value), n = value;
        else st = P.get_real(P.component, &vr, 1, &n);
        if (plant_check(st, "getting nSensors", 0, 0)) fail("argument --plant: %s: %s", plant_name(), P.error);
    }
    if (!(n >= MVP_MIN_SENSORS && n <= MVP_MAX_SENSORS && n == floor(n)))
        fail("argument --param: %s: nSensors = %g is not a number of accelerometers (%d..%d)", plant_name(), n,
             MVP_MIN_SENSORS, MVP_MAX_SENSORS);
    if ((int)n > S.n_sensor_vrs)
        fail("argument --plant: %s lacks the plant interface (inputs legForce[1..6], outputs sensorAccel[1..%d], "
             "platformAccel[1..6]): no sensorAccel[%d]", plant_name(), (int)n, S.n_sensor_vrs + 1);
    S.n_sensors = (int)n;
    S.channels = MVP_SENSOR_CHANNELS(S.n_sensors);
    memcpy(S.reading_vr, S.sensor_vr, (size_t)S.n_sensors * sizeof *S.reading_vr);
    memcpy(S.reading_vr + S.n_sensors, S.platform_vr, sizeof S.platform_vr);
    S.frame_samples = S.max_samples_per_frame;
    if (S.frame_samples > MVP_FRAME_MAX_VALUES / S.channels) S.frame_samples = MVP_FRAME_MAX_VALUES / S.channels;
}

/* ---- the drive log (--drive-log: session uint32, sample int64, force float64 n x 6, as numpy's .npz) -- */

static struct {
    uint32_t *session;
    int64_t *sample;
    double *force;                       /* 6 per entry */
    size_t count, capacity;
} DL;

static void drive_log_add(uint32_t session, int64_t sample, const double force[MVP_COMMAND_CHANNELS])
{
    if (!S.drive_log) return;
    if (DL.count == DL.capacity) {
        size_t cap = DL.capacity ? 2 * DL.capacity : 4096;
        uint32_t *a = realloc(DL.session, cap * sizeof *a);
        if (a) DL.session = a;
        int64_t *b = realloc(DL.sample, cap * sizeof *b);
        if (b) DL.sample = b;
        double *c = realloc(DL.force, cap * MVP_COMMAND_CHANNELS * sizeof *c);
        if (c) DL.force = c;
        if (!a || !b || !c) return;       /* out of memory: the log stops growing */
        DL.capacity = cap;
    }
    DL.session[DL.count] = session;
    DL.sample[DL.count] = sample;
    memcpy(DL.force + MVP_COMMAND_CHANNELS * DL.count, force, MVP_COMMAND_CHANNELS * sizeof *force);
    DL.count++;
}

static void put16(uint8_t *p, unsigned v) { p[0] = (uint8_t)v; p[1] = (uint8_t)(v >> 8); }
static void put32(uint8_t *p, uint32_t v) { for (int i = 0; i < 4; i++) p[i] = (uint8_t)(v >> (8 * i)); }

/* one .npy member (format 1.0) of an uncompressed zip: its bytes in *out (malloc'ed) */
static size_t npy_bytes(const char *descr, const char *shape, const void *data, size_t nbytes, uint8_t **out)
{
    char header[256];
    int n = snprintf(header, sizeof header, "{'descr': '%s', 'fortran_order': False, 'shape': %s, }", descr, shape);
    size_t total = 10 + (size_t)n + 1;
    size_t padded = (total + 63) / 64 * 64;
    uint8_t *b = malloc(padded + nbytes);
    if (!b) return 0;
    memcpy(b, "\x93NUMPY\x01\x00", 8);
    put16(b + 8, (unsigned)(padded - 10));
    memcpy(b + 10, header, (size_t)n);
    memset(b + 10 + n, ' ', padded - 10 - (size_t)n - 1);
    b[padded - 1] = '\n';
    if (nbytes) memcpy(b + padded, data, nbytes);
    *out = b;
    return padded + nbytes;
}

static void write_drive_log(void)
{
    if (!S.drive_log) return;
    char shape1[64], shape2[64], tmp[4096];
    snprintf(shape1, sizeof shape1, "(%zu,)", DL.count);
    snprintf(shape2, sizeof shape2, "(%zu, %d)", DL.count, MVP_COMMAND_CHANNELS);
    const char *names[3] = {"session.npy", "sample.npy", "force.npy"};
    uint8_t *member[3] = {NULL, NULL, NULL};
    size_t size[3];
    size[0] = npy_bytes("<u4", shape1, DL.session, DL.count * sizeof *DL.session, &member[0]);
    size[1] = npy_bytes("<i8", shape1, DL.sample, DL.count * sizeof *DL.sample, &member[1]);
    size[2] = npy_bytes("<f8", shape2, DL.force, DL.count * MVP_COMMAND_CHANNELS * sizeof *DL.force, &member[2]);
    snprintf(tmp, sizeof tmp, "%s.tmp", S.drive_log);
    FILE *f = fopen(tmp, "wb");
    if (!f || !size[0] || !size[1] || !size[2]) {
        if (f) fclose(f);
        say("cannot write the drive log %s", S.drive_log);
        goto done;
    }
    uint32_t offset[3], crc[3], at = 0;
    for (int i = 0; i < 3; i++) {                       /* local headers and data (stored) */
        uint8_t h[30] = {0};
        size_t name_len = strlen(names[i]);
        crc[i] = mvp_crc32(member[i], size[i]);
        put32(h, 0x04034b50u);
        put16(h + 4, 20);
        put16(h + 10, 0);                                /* time */
        put16(h + 12, (1 << 5) | 1);                     /* date: 1980-01-01 */
        put32(h + 14, crc[i]);
        put32(h + 18, (uint32_t)size[i]);
        put32(h + 22, (uint32_t)size[i]);
        put16(h + 26, (unsigned)name_len);
        offset[i] = at;
        fwrite(h, 1, 30, f);
        fwrite(names[i], 1, name_len, f);
        fwrite(member[i], 1, size[i], f);
        at += (uint32_t)(30 + name_len + size[i]);
    }
    uint32_t central = at, central_size = 0;
    for (int i = 0; i < 3; i++) {                       /* central directory */
        uint8_t h[46] = {0};
        size_t name_len = strlen(names[i]);
        put32(h, 0x02014b50u);
        put16(h + 4, 20);
        put16(h + 6, 20);
        put16(h + 14, (1 << 5) | 1);
        put32(h + 16, crc[i]);
        put32(h + 20, (uint32_t)size[i]);
        put32(h + 24, (uint32_t)size[i]);
        put16(h + 28, (unsigned)name_len);
        put32(h + 42, offset[i]);
        fwrite(h, 1, 46, f);
        fwrite(names[i], 1, name_len, f);
        central_size += (uint32_t)(46 + name_len);
    }
    uint8_t end[22] = {0};
    put32(end, 0x06054b50u);
    put16(end + 8, 3);
    put16(end + 10, 3);
    put32(end + 12, central_size);
    put32(end + 16, central);
    fwrite(end, 1, 22, f);
    if (fclose(f) == 0) rename(tmp, S.drive_log);
    else unlink(tmp);
done:
    for (int i = 0; i < 3; i++) free(member[i]);
}

/* ---- the session ---------------------------------------------------------- */

typedef struct {
    int active;
    uint32_t id;
    struct sockaddr_in peer;
    double start_time;
    uint8_t welcome[MVP_FRAME_OVERHEAD_BYTES + 8 * (MVP_CONFIG_VALUES + MVP_SENSOR_CHANNELS_MAX)];
    size_t welcome_len;
    int64_t last_command_ns;
    uint32_t tx_sequence;
    int64_t next_sample;
    double drive[MVP_COMMAND_CHANNELS];
    /* lockstep */
    uint8_t *last_reply;
    size_t last_reply_len;
    int64_t last_key_first;
    int last_key_count;
    /* real time */
    int clock_started;
    int64_t clock_start_ns;
    int64_t first_commanded;             /* -1: none yet */
    int64_t horizon;                     /* samples: MAX_COMMAND_LEAD_S of rig time */
    int64_t pending_mask;
    int64_t *pending_index;              /* ring by sample: which sample a slot holds (-1 none) */
    double (*pending)[MVP_COMMAND_CHANNELS];
    int64_t history_count;               /* samples appended so far (the ring keeps the last 4096) */
    int64_t history_index[HISTORY_SAMPLES];
    double history[HISTORY_SAMPLES][MVP_SENSOR_CHANNELS_MAX];   /* S.channels values each */
    uint8_t history_late[HISTORY_SAMPLES];
    /* ramp-down */
    int ramping;
    int64_t ramp_first, ramp_samples;
    double ramp_drive0[MVP_COMMAND_CHANNELS];
    int ramp_reason;
} session_t;

static session_t SS;                     /* the current session (SS.active) */
static int sessions_done;
static uint32_t ended_id[ENDED_KEPT];
static int ended_reason[ENDED_KEPT], ended_count;
static int block_samples;                /* real time: samples per SENSOR frame */
static double ts_wall_ns;                /* wall-clock ns per rig sample */
static mvp_frame TX;                     /* the frame being built */
static uint8_t tx_bytes[MVP_FRAME_MAX_BYTES];
static void write_stats(const char *stopped);

static const char *FAREWELL_NAMES[] = {"bye", "watchdog", "rig_error", "unknown_session"};
static const char *REFUSE_NAMES[] = {"", "sample_period", "channels", "mode", "busy", "config"};

static int same_peer(const struct sockaddr_in *a, const struct sockaddr_in *b)
{
    return a->sin_addr.s_addr == b->sin_addr.s_addr && a->sin_port == b->sin_port;
}

/* encode TX (with the session's next sequence number when `s`) and send it; its bytes stay in tx_bytes */
static size_t send_frame(session_t *s, const struct sockaddr_in *to, uint8_t kind, uint32_t session, uint16_t status,
                         int64_t first, uint16_t n, uint16_t c)
{
    TX.kind = kind;
    TX.status = status;
    TX.session = session;
    TX.sequence = s ? s->tx_sequence++ : 0;
    TX.first_sample = first;
    TX.sample_count = n;
    TX.channel_count = c;
    size_t len = 0;
    if (mvp_frame_encode(&TX, tx_bytes, sizeof tx_bytes, &len) != MVP_FRAME_OK) return 0;
    link_send(tx_bytes, len, to);
    rig_count[C_frames_sent]++;
    return len;
}

static void session_free(void)
{
    free(SS.last_reply);
    free(SS.pending_index);
    free(SS.pending);
    SS.last_reply = NULL;
    SS.pending_index = NULL;
    SS.pending = NULL;
    SS.active = 0;
}

static void end_session(int reason)
{
    send_frame(&SS, &SS.peer, MVP_KIND_FAREWELL, SS.id, (uint16_t)reason, 0, 0, 0);
    plant_stop();
    ended_id[ended_count % ENDED_KEPT] = SS.id;
    ended_reason[ended_count % ENDED_KEPT] = reason;
    ended_count++;
    uint32_t id = SS.id;
    int64_t samples = SS.next_sample;
    session_free();
    sessions_done++;
    rig_count[C_sessions_ended_bye + reason]++;
    say("session %#010x ended (%s) after %lld samples", (unsigned)id, FAREWELL_NAMES[reason], (long long)samples);
    write_stats(NULL);
}

/* the plant failed (Error or Fatal): end the session at once, no ramp (it cannot be stepped) */
static void plant_failed(void)
{
    rig_count[C_plant_errors]++;
    if (!SS.active) {
        say("the plant failed: %s", P.error);
        plant_stop();
        return;
    }
    say("session %#010x: the plant failed at sample %lld: %s", (unsigned)SS.id, (long long)SS.next_sample, P.error);
    end_session(MVP_FAREWELL_RIG_ERROR);
}

/* hold force over the next sample; 0 or -1 (the plant failed) */
static int apply(const double force[MVP_COMMAND_CHANNELS], int late, double reading[MVP_SENSOR_CHANNELS_MAX])
{
    if (plant_step(SS.next_sample, force, reading)) return -1;
    drive_log_add(SS.id, SS.next_sample, force);
    int slot = (int)(SS.history_count % HISTORY_SAMPLES);
    SS.history_index[slot] = SS.next_sample;
    memcpy(SS.history[slot], reading, (size_t)S.channels * sizeof *reading);
    SS.history_late[slot] = (uint8_t)late;
    SS.history_count++;
    SS.next_sample++;
    rig_count[C_samples_stepped]++;
    return 0;
}

static void ramp_force(int64_t j, double force[MVP_COMMAND_CHANNELS])
{
    double x = (double)(j - SS.ramp_first + 1) / (double)SS.ramp_samples;
    if (x > 1.0) x = 1.0;
    for (int i = 0; i < MVP_COMMAND_CHANNELS; i++) force[i] = SS.ramp_drive0[i] * 0.5 * (1.0 + cos(M_PI * x));
}

static void set_ramp(int reason)
{
    long samples = lrint(S.ramp_down / S.sample_period);
    SS.ramping = 1;
    SS.ramp_first = SS.next_sample;
    SS.ramp_samples = samples < 1 ? 1 : samples;
    memcpy(SS.ramp_drive0, SS.drive, sizeof SS.drive);
    SS.ramp_reason = reason;
}

/* step the plant through the whole ramp at once, then end the session */
static void ramp_down_now(int reason)
{
    if (!SS.ramping) set_ramp(reason);
    int nonzero = 0;
    for (int i = 0; i < MVP_COMMAND_CHANNELS; i++) nonzero |= SS.ramp_drive0[i] != 0.0;
    double force[MVP_COMMAND_CHANNELS], reading[MVP_SENSOR_CHANNELS_MAX];
    if (nonzero) {
        while (SS.next_sample < SS.ramp_first + SS.ramp_samples) {
            ramp_force(SS.next_sample, force);
            if (apply(force, 0, reading)) {
                plant_failed();
                return;
            }
        }
    }
    end_session(SS.ramp_reason);
}

static void begin_ramp_down(int reason)
{
    if (SS.ramping) return;
    set_ramp(reason);
    if (S.mode == MVP_MODE_LOCKSTEP || !SS.clock_started) ramp_down_now(reason);
}

/* ---- handshake ---- */

/* the rig's configuration vector (WELCOME, REFUSE) into v[0 .. MVP_CONFIG_VALUES - 1] */
static void fill_config(double *v, double start_time)
{
    memset(v, 0, MVP_CONFIG_VALUES * sizeof *v);
    v[MVP_CONFIG_SAMPLE_PERIOD] = S.sample_period;
    v[MVP_CONFIG_COMMAND_CHANNELS] = MVP_COMMAND_CHANNELS;
    v[MVP_CONFIG_SENSOR_CHANNELS] = S.channels;
    v[MVP_CONFIG_MODE] = S.mode;
    v[MVP_CONFIG_MAX_SAMPLES_PER_FRAME] = S.frame_samples;
    v[MVP_CONFIG_START_TIME] = start_time;
    v[MVP_CONFIG_WATCHDOG_TIMEOUT] = S.watchdog;
    v[MVP_CONFIG_RAMP_DOWN_TIME] = S.ramp_down;
}

/* REFUSE, with the rig's configuration (so that the adapter can say what differs); `detail` for the log */
static void refuse(const mvp_frame *f, const struct sockaddr_in *from, int reason, const char *detail)
{
    rig_count[C_hello_refused_sample_period + reason - 1]++;
    if (detail && *detail) say("refused session %#010x: %s: %s", (unsigned)f->session, REFUSE_NAMES[reason], detail);
    else say("refused session %#010x: %s", (unsigned)f->session, REFUSE_NAMES[reason]);
    fill_config(TX.values, f->sample_count == 1 ? f->values[MVP_CONFIG_START_TIME] : 0.0);
    send_frame(NULL, from, MVP_KIND_REFUSE, f->session, (uint16_t)reason, 0, 1, MVP_CONFIG_VALUES);
}

static void on_hello(const mvp_frame *f, const struct sockaddr_in *from)
{
    if (SS.active) {
        if (f->session == SS.id && same_peer(from, &SS.peer)) link_send(SS.welcome, SS.welcome_len, from);
        else refuse(f, from, MVP_REFUSE_BUSY, NULL);
        return;
    }
    const double *config = f->values;
    char detail[512];
    if (f->session == 0 || config[MVP_CONFIG_MAX_SAMPLES_PER_FRAME] < 1)
        return refuse(f, from, MVP_REFUSE_CONFIG, "no session id or no samples per frame");
    if (fabs(config[MVP_CONFIG_SAMPLE_PERIOD] - S.sample_period) > 1e-9 * S.sample_period) {
        snprintf(detail, sizeof detail, "the adapter's sample period is %.9g s, the rig's %.9g s",
                 config[MVP_CONFIG_SAMPLE_PERIOD], S.sample_period);
        return refuse(f, from, MVP_REFUSE_SAMPLE_PERIOD, detail);
    }
    if (config[MVP_CONFIG_COMMAND_CHANNELS] != MVP_COMMAND_CHANNELS) {
        snprintf(detail, sizeof detail, "the adapter has %g command channels, the rig %d",
                 config[MVP_CONFIG_COMMAND_CHANNELS], MVP_COMMAND_CHANNELS);
        return refuse(f, from, MVP_REFUSE_CHANNELS, detail);
    }
    if (config[MVP_CONFIG_SENSOR_CHANNELS] != S.channels) {
        double asked = config[MVP_CONFIG_SENSOR_CHANNELS];
        snprintf(detail, sizeof detail, "the adapter asks for %g sensor channels (nSensors = %g accelerometers + %d), "
                 "the rig's plant has %d accelerometers (%d sensor channels)", asked, asked - MVP_PLATFORM_CHANNELS,
                 MVP_PLATFORM_CHANNELS, S.n_sensors, S.channels);
        return refuse(f, from, MVP_REFUSE_CHANNELS, detail);
    }
    if (config[MVP_CONFIG_MODE] != S.mode) {
        snprintf(detail, sizeof detail, "the adapter asks for mode %g, the rig runs in mode %d (%s)",
                 config[MVP_CONFIG_MODE], S.mode, S.mode == MVP_MODE_LOCKSTEP ? "lockstep" : "realtime");
        return refuse(f, from, MVP_REFUSE_MODE, detail);
    }
    double start_time = config[MVP_CONFIG_START_TIME];
    double reading[MVP_SENSOR_CHANNELS_MAX];
    if (plant_start(start_time, reading)) {
        rig_count[C_plant_errors]++;
        say("session %#010x: the plant did not start: %s", (unsigned)f->session, P.error);
        return refuse(f, from, MVP_REFUSE_CONFIG, NULL);
    }
    memset(&SS, 0, sizeof SS);
    SS.id = f->session;
    SS.peer = *from;
    SS.start_time = start_time;
    SS.last_command_ns = now_ns();
    SS.first_commanded = -1;
    SS.last_key_first = -1;
    SS.horizon = (int64_t)(MAX_COMMAND_LEAD_S / S.sample_period);
    int64_t ring = 1;
    while (ring <= SS.horizon + 1) ring <<= 1;
    SS.pending_mask = ring - 1;
    if (S.mode == MVP_MODE_REALTIME) {
        SS.pending_index = malloc((size_t)ring * sizeof *SS.pending_index);
        SS.pending = malloc((size_t)ring * sizeof *SS.pending);
        if (!SS.pending_index || !SS.pending) {
            session_free();
            plant_stop();
            say("session %#010x: out of memory", (unsigned)f->session);
            return refuse(f, from, MVP_REFUSE_CONFIG, NULL);
        }
        for (int64_t i = 0; i < ring; i++) SS.pending_index[i] = -1;
    }
    /* WELCOME: our configuration, then the reading at t0; sequence 0 */
    double *v = TX.values;
    fill_config(v, start_time);
    memcpy(v + MVP_CONFIG_VALUES, reading, (size_t)S.channels * sizeof *reading);
    SS.tx_sequence = 0;
    size_t len = send_frame(&SS, from, MVP_KIND_WELCOME, f->session, 0, 0, 1,
                            (uint16_t)(MVP_CONFIG_VALUES + S.channels));
    memcpy(SS.welcome, tx_bytes, len);
    SS.welcome_len = len;
    SS.active = 1;
    rig_count[C_sessions_started]++;
    char host[INET_ADDRSTRLEN];
    inet_ntop(AF_INET, &from->sin_addr, host, sizeof host);
    say("session %#010x from %s:%d: %s, Ts = %g s, t0 = %g s", (unsigned)SS.id, host, ntohs(from->sin_port),
        S.mode == MVP_MODE_LOCKSTEP ? "lockstep" : "realtime", S.sample_period, start_time);
}

static void answer_stranger(const mvp_frame *f, const struct sockaddr_in *from)
{
    rig_count[C_frames_unknown_session]++;
    if (f->kind != MVP_KIND_COMMAND && f->kind != MVP_KIND_BYE) return;
    int reason = MVP_FAREWELL_UNKNOWN_SESSION;
    int kept = ended_count < ENDED_KEPT ? ended_count : ENDED_KEPT;
    for (int i = 0; i < kept; i++)
        if (ended_id[i] == f->session) reason = ended_reason[i];
    send_frame(NULL, from, MVP_KIND_FAREWELL, f->session, (uint16_t)reason, 0, 0, 0);
}

/* ---- lockstep: apply a COMMAND, answer with its SENSOR samples ---- */

static int on_command_lockstep(const mvp_frame *f)
{
    if (SS.ramping) return 0;
    if ((size_t)f->sample_count * S.channels > MVP_FRAME_MAX_VALUES) {
        rig_count[C_frames_unexpected]++;      /* its answer would not fit a frame: not applied */
        return 0;
    }
    if (f->first_sample == SS.next_sample) {
        static double readings[MVP_FRAME_MAX_VALUES + MVP_SENSOR_CHANNELS_MAX];   /* S.channels a sample */
        for (int i = 0; i < f->sample_count; i++) {
            memcpy(SS.drive, f->values + i * MVP_COMMAND_CHANNELS, sizeof SS.drive);
            if (apply(SS.drive, 0, readings + (size_t)i * S.channels)) return -1;
        }
        rig_count[C_commands_applied] += f->sample_count;
        memcpy(TX.values, readings, (size_t)f->sample_count * S.channels * sizeof *readings);
        size_t len = send_frame(&SS, &SS.peer, MVP_KIND_SENSOR, SS.id, 0, f->first_sample, f->sample_count,
                                (uint16_t)S.channels);
        uint8_t *copy = realloc(SS.last_reply, len ? len : 1);
        if (copy) {
            memcpy(copy, tx_bytes, len);
            SS.last_reply = copy;
            SS.last_reply_len = len;
            SS.last_key_first = f->first_sample;
            SS.last_key_count = f->sample_count;
        }
    } else if (f->first_sample == SS.last_key_first && f->sample_count == SS.last_key_count && SS.last_reply) {
        link_send(SS.last_reply, SS.last_reply_len, &SS.peer);      /* the adapter missed our answer */
        rig_count[C_commands_repeated]++;
    } else {
        rig_count[C_commands_out_of_order]++;
    }
    return 0;
}

/* ---- real time: commands stamped for samples, applied on the rig's clock ---- */

static void on_command_realtime(const mvp_frame *f)
{
    if (!SS.clock_started) {
        SS.clock_started = 1;
        SS.clock_start_ns = now_ns();
        say("session %#010x: clock started at the first command (sample %lld)", (unsigned)SS.id,
            (long long)f->first_sample);
    }
    if (SS.first_commanded < 0 || f->first_sample < SS.first_commanded)
        SS.first_commanded = f->first_sample > SS.next_sample ? f->first_sample : SS.next_sample;
    if (f->first_sample + f->sample_count - 1 < SS.next_sample) rig_count[C_command_frames_late]++;
    int64_t horizon = SS.next_sample + SS.horizon;
    for (int i = 0; i < f->sample_count; i++) {
        int64_t j = f->first_sample + i;
        if (j < SS.next_sample || j >= horizon) continue;
        int64_t slot = j & SS.pending_mask;
        if (SS.pending_index[slot] == j) continue;                 /* keep the first copy */
        SS.pending_index[slot] = j;
        memcpy(SS.pending[slot], f->values + i * MVP_COMMAND_CHANNELS, sizeof SS.pending[slot]);
    }
}

static int64_t block_due(void)
{
    return SS.clock_start_ns + (int64_t)((double)(SS.next_sample + block_samples) * ts_wall_ns);
}

/* step the plant over the next block and send it (with earlier blocks' samples repeated) */
static int realtime_block(void)
{
    uint16_t status = 0;
    int64_t first = SS.next_sample;
    double force[MVP_COMMAND_CHANNELS], reading[MVP_SENSOR_CHANNELS_MAX];
    for (int b = 0; b < block_samples; b++) {
        int64_t j = SS.next_sample;
        int late = 0;
        if (SS.ramping) {
            ramp_force(j, force);
            status |= MVP_SENSOR_STATUS_RAMPING;
        } else {
            int64_t slot = j & SS.pending_mask;
            if (SS.pending_index[slot] == j) {
                memcpy(SS.drive, SS.pending[slot], sizeof SS.drive);
                SS.pending_index[slot] = -1;
            } else if (SS.first_commanded >= 0 && j >= SS.first_commanded) {
                rig_count[C_samples_command_late]++;
                late = 1;
            }
            memcpy(force, SS.drive, sizeof force);
        }
        if (apply(force, late, reading)) return -1;
        if (SS.ramping && j >= SS.ramp_first + SS.ramp_samples - 1) break;
    }
    int64_t fresh = SS.next_sample - first;
    int64_t total = fresh * (1 + S.sensor_repeat_frames);
    if (total > S.frame_samples) total = S.frame_samples;
    int64_t kept = SS.history_count < HISTORY_SAMPLES ? SS.history_count : HISTORY_SAMPLES;
    if (total > kept) total = kept;
    int64_t start = SS.history_count - total;
    for (int64_t i = 0; i < total; i++) {
        int slot = (int)((start + i) % HISTORY_SAMPLES);
        memcpy(TX.values + i * S.channels, SS.history[slot], (size_t)S.channels * sizeof SS.history[slot][0]);
        if (SS.history_late[slot]) status |= MVP_SENSOR_STATUS_COMMAND_LATE;
    }
    int64_t first_sent = SS.history_index[(int)(start % HISTORY_SAMPLES)];
    send_frame(&SS, &SS.peer, MVP_KIND_SENSOR, SS.id, status, first_sent, (uint16_t)total, (uint16_t)S.channels);
    return 0;
}

/* watchdog, then the real-time blocks that are due (at most 100, then serve the socket again) */
static void on_clock(int64_t now)
{
    if (!SS.active) return;
    if (!SS.ramping && now - SS.last_command_ns > (int64_t)(S.watchdog * 1e9)) {
        rig_count[C_watchdog_trips]++;
        say("session %#010x: watchdog: no command for %g s, ramping the drive to zero", (unsigned)SS.id, S.watchdog);
        if (S.mode == MVP_MODE_REALTIME && !SS.clock_started) {
            end_session(MVP_FAREWELL_WATCHDOG);
            return;
        }
        begin_ramp_down(MVP_FAREWELL_WATCHDOG);
        if (!SS.active) return;
    }
    if (S.mode != MVP_MODE_REALTIME || !SS.clock_started) return;
    for (int i = 0; i < 100 && SS.active; i++) {
        int64_t due = block_due(), t = now_ns();
        if (t < due) break;
        int64_t lag = t - due;
        int64_t lag_us = (lag + 500) / 1000;
        if (lag_us > max_block_lag_us) max_block_lag_us = lag_us;
        if (lag_us > 50000) rig_count[C_blocks_overrun]++;
        block_histogram[mvp_lateness_bin(lag)]++;
        blocks_run++;
        if ((double)lag > block_samples * ts_wall_ns) blocks_late++;
        if (lag > worst_block_lag_ns) worst_block_lag_ns = lag;
        if (realtime_block()) {
            plant_failed();
            return;
        }
        if (SS.ramping && SS.next_sample >= SS.ramp_first + SS.ramp_samples) end_session(SS.ramp_reason);
    }
}

static const char *REJECT_NAMES[] = {"", "too_short", "bad_magic", "bad_version", "bad_kind", "too_large",
                                     "bad_length", "bad_checksum", "bad_shape", "not_finite"};

static mvp_frame RX;

static void on_datagram(const dgram *d)
{
    mvp_frame_result r = mvp_frame_decode(d->data, d->len, &RX);
    if (r != MVP_FRAME_OK) {
        rig_count[C_frames_rejected]++;
        if (r >= MVP_FRAME_TOO_SHORT && r <= MVP_FRAME_NOT_FINITE) rig_count[C_frames_rejected_too_short + r - 1]++;
        (void)REJECT_NAMES;
        return;
    }
    rig_count[C_frames_received]++;
    if (RX.kind == MVP_KIND_HELLO) {
        on_hello(&RX, &d->addr);
    } else if (!SS.active || RX.session != SS.id || !same_peer(&d->addr, &SS.peer)) {
        answer_stranger(&RX, &d->addr);
    } else if (RX.kind == MVP_KIND_COMMAND) {
        SS.last_command_ns = now_ns();
        if (S.mode == MVP_MODE_LOCKSTEP) {
            if (on_command_lockstep(&RX)) plant_failed();
        } else {
            on_command_realtime(&RX);
        }
    } else if (RX.kind == MVP_KIND_BYE) {
        begin_ramp_down(MVP_FAREWELL_BYE);
    } else {
        rig_count[C_frames_unexpected]++;
    }
}

/* ---- the stats file (counters, injected faults, the clock's timing) ---- */

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        if (*s == '"' || *s == '\\') fprintf(f, "\\%c", *s);
        else if ((unsigned char)*s < 0x20) fprintf(f, "\\u%04x", *s);
        else fputc(*s, f);
    }
    fputc('"', f);
}

static void write_stats(const char *stopped)
{
    if (!S.stats_file) return;
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s.tmp", S.stats_file);
    FILE *f = fopen(tmp, "w");
    if (!f) return;
    fprintf(f, "{\n \"rig\": {");
    int first = 1;
    for (int i = 0; i < N_RIG_COUNTERS; i++) {
        if (!rig_count[i]) continue;
        fprintf(f, "%s\n  \"%s\": %lld", first ? "" : ",", RIG_NAMES[i], (long long)rig_count[i]);
        first = 0;
    }
    if (max_block_lag_us >= 0) fprintf(f, "%s\n  \"max_block_lag_us\": %lld", first ? "" : ",", (long long)max_block_lag_us);
    fprintf(f, "\n },\n \"faults\": {");
    first = 1;
    for (int i = 0; i < N_FAULT_COUNTERS; i++) {
        if (!fault_count[i]) continue;
        fprintf(f, "%s\n  \"%s\": %lld", first ? "" : ",", FAULT_NAMES[i], (long long)fault_count[i]);
        first = 0;
    }
    fprintf(f, "\n },\n \"sessions\": %d,\n \"stopped\": ", sessions_done);
    if (stopped) json_string(f, stopped);
    else fprintf(f, "null");
    fprintf(f, ",\n \"timing\": {\"blocks\": %lld, \"late_blocks\": %lld, \"worst_block_lag_s\": %.9f, "
               "\"block_samples\": %d, \"block_period_s\": %.9f,\n  \"lateness_histogram\": {\"edges_s\": [",
            (long long)blocks_run, (long long)blocks_late, worst_block_lag_ns * 1e-9, block_samples,
            block_samples * ts_wall_ns * 1e-9);
    for (int i = 0; i < MVP_LATENESS_BINS - 1; i++) fprintf(f, "%s%.6g", i ? ", " : "", MVP_LATENESS_EDGES_NS[i] * 1e-9);
    fprintf(f, "], \"counts\": [");
    for (int i = 0; i < MVP_LATENESS_BINS; i++) fprintf(f, "%s%lld", i ? ", " : "", (long long)block_histogram[i]);
    fprintf(f, "]},\n  \"definitions\": {\"lateness\": \"how long after its due time on the rig clock "
               "(clock start + its last sample's end x Ts / realtime_factor) a block of samples was stepped and sent\", "
               "\"late_blocks\": \"blocks stepped more than one block period after their due time\"}}\n}\n");
    if (fclose(f) == 0) rename(tmp, S.stats_file);
    else unlink(tmp);
}

/* ---- the main loop -------------------------------------------------------- */

static void on_signal(int signum) { stop_signal = signum; }

static const char *signal_name(int signum)
{
    switch (signum) {
    case SIGTERM: return "SIGTERM";
    case SIGINT: return "SIGINT";
    case SIGHUP: return "SIGHUP";
    default: return "signal";
    }
}

static int64_t seconds_ns(double s) { return isfinite(s) && s < 9e9 ? (int64_t)(s * 1e9) : INT64_MAX / 4; }

static int64_t next_wakeup(int64_t now, int64_t idle_deadline)
{
    int64_t wake = now + 100000000;
    if (!SS.active) return wake < idle_deadline ? wake : idle_deadline;
    int64_t watchdog = SS.last_command_ns + (int64_t)(S.watchdog * 1e9);
    if (watchdog < wake) wake = watchdog;
    if (S.mode == MVP_MODE_REALTIME && SS.clock_started) {
        int64_t due = block_due();
        if (due < wake) wake = due;
    }
    return wake;
}

static void serve(void)
{
    char why[256];
    int64_t start = now_ns(), t_end = start + seconds_ns(S.max_runtime);
    int64_t idle_since = start, next_parent_check = 0;
    for (;;) {
        int64_t now = now_ns();
        if (stop_signal) {
            snprintf(why, sizeof why, "stop requested (%s)", signal_name(stop_signal));
            break;
        }
        if (S.parent_pid && now >= next_parent_check) {
            next_parent_check = now + PARENT_CHECK_NS;
            if (getppid() != (pid_t)S.parent_pid) {
                snprintf(why, sizeof why, "parent process %ld gone", S.parent_pid);
                break;
            }
        }
        if (now >= t_end) {
            snprintf(why, sizeof why, "maximum run time reached");
            break;
        }
        if (!SS.active) {
            if (S.sessions && sessions_done >= S.sessions) {
                snprintf(why, sizeof why, "%d session(s) served", sessions_done);
                break;
            }
            if (now - idle_since >= seconds_ns(S.idle_timeout)) {
                snprintf(why, sizeof why, "no session for %g s", S.idle_timeout);
                break;
            }
        }
        int64_t deadline = next_wakeup(now, idle_since + seconds_ns(S.idle_timeout));
        if (deadline > t_end) deadline = t_end;
        int had_session = SS.active;
        dgram *d = link_receive(deadline);
        if (d) {
            on_datagram(d);
            free(d);
        }
        on_clock(now_ns());
        if (had_session && !SS.active) idle_since = now_ns();
    }
    if (SS.active) {
        say("session %#010x: %s: ramping the drive to zero", (unsigned)SS.id, why);
        ramp_down_now(MVP_FAREWELL_RIG_ERROR);
    }
    flush_all(1.0);
    say("stopped: %s", why);
    write_stats(why);
}

/* ---- options --------------------------------------------------------------- */

static int remove_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)st, (void)flag, (void)ftw;
    return remove(path);
}

static void remove_extracted_plant(void)
{
    if (S.remove_dir && S.remove_dir[0] == '/') nftw(S.remove_dir, remove_entry, 16, FTW_DEPTH | FTW_PHYS);
}

static int count_entry(const char *path, const struct stat *st, int flag, struct FTW *ftw)
{
    (void)path, (void)st, (void)ftw;
    return flag == FTW_F;                         /* stop at the first file */
}

/* whether the plant has resources (files under <remove_dir>/resources) it may read per session */
static int has_resources(void)
{
    char path[4096];
    snprintf(path, sizeof path, "%s/resources", S.remove_dir);
    return nftw(path, count_entry, 16, FTW_PHYS) == 1;
}

static double number(const char *key, const char *text)
{
    char *end;
    errno = 0;
    double x = strtod(text, &end);
    if (end == text || *end || errno == ERANGE) fail("argument --%s: expected a number, got '%s'", key, text);
    return x;
}

/* a comma-separated list of `least`..`most` value references into out; returns how many */
static int vr_list(const char *key, const char *text, unsigned int *out, int least, int most)
{
    const char *p = text;
    for (int i = 0; i < most; i++) {
        char *end;
        unsigned long v = strtoul(p, &end, 10);
        if (end == p || (*end != ',' && *end)) break;
        out[i] = (unsigned int)v;
        if (!*end) {
            if (i + 1 < least) break;
            return i + 1;
        }
        p = end + 1;
    }
    if (least == most) fail("argument --%s: expected %d value references", key, least);
    fail("argument --%s: expected %d to %d value references", key, least, most);
    return 0;
}

static void parse(int argc, char **argv)
{
    S.fd = -1;
    S.mode = -1;
    S.sample_period = 1e-4;
    S.realtime_factor = 1.0;
    S.watchdog = 2.0;
    S.ramp_down = 0.1;
    S.sensor_repeat_frames = 3;
    S.max_samples_per_frame = 256;
    S.sessions = 1;
    S.idle_timeout = 60.0;
    S.max_runtime = 3600.0;
    S.reorder_delay = 0.002;
    S.label = "the plant";
    S.resource_uri = "file:///tmp/";
    int have_force = 0, have_sensors = 0, have_platform = 0;
    for (int i = 1; i < argc; i++) {
        char *arg = argv[i];
        if (strncmp(arg, "--", 2) != 0 || !strchr(arg, '=')) fail("unexpected argument '%s' (options are --name=value)", arg);
        char *key = arg + 2, *value = strchr(arg, '=');
        *value++ = '\0';
        if (!strcmp(key, "fd")) S.fd = (int)number(key, value);
        else if (!strcmp(key, "port")) S.port = (int)number(key, value);
        else if (!strcmp(key, "host")) S.host = value;
        else if (!strcmp(key, "ready-file")) S.ready_file = value;
        else if (!strcmp(key, "stats-file")) S.stats_file = value;
        else if (!strcmp(key, "label")) S.label = value;
        else if (!strcmp(key, "library")) S.library = value;
        else if (!strcmp(key, "remove-dir")) S.remove_dir = value;
        else if (!strcmp(key, "drive-log")) S.drive_log = value;
        else if (!strcmp(key, "guid")) S.guid = value;
        else if (!strcmp(key, "resource-uri")) S.resource_uri = value;
        else if (!strcmp(key, "mode")) S.mode = !strcmp(value, "realtime") ? MVP_MODE_REALTIME : !strcmp(value, "lockstep") ? MVP_MODE_LOCKSTEP : -2;
        else if (!strcmp(key, "sample-period")) S.sample_period = number(key, value);
        else if (!strcmp(key, "realtime-factor")) S.realtime_factor = number(key, value);
        else if (!strcmp(key, "watchdog")) S.watchdog = number(key, value);
        else if (!strcmp(key, "ramp-down")) S.ramp_down = number(key, value);
        else if (!strcmp(key, "tolerance")) S.tolerance = number(key, value), S.has_tolerance = 1;
        else if (!strcmp(key, "sensor-frame-samples")) S.sensor_frame_samples = (int)number(key, value);
        else if (!strcmp(key, "sensor-repeat-frames")) S.sensor_repeat_frames = (int)number(key, value);
        else if (!strcmp(key, "max-samples-per-frame")) S.max_samples_per_frame = (int)number(key, value);
        else if (!strcmp(key, "sessions")) S.sessions = (int)number(key, value);
        else if (!strcmp(key, "idle-timeout")) S.idle_timeout = number(key, value);
        else if (!strcmp(key, "max-runtime")) S.max_runtime = number(key, value);
        else if (!strcmp(key, "parent-pid")) S.parent_pid = (long)number(key, value);
        else if (!strcmp(key, "rt-priority")) S.rt_priority = (int)number(key, value);
        else if (!strcmp(key, "latency")) S.latency = number(key, value);
        else if (!strcmp(key, "jitter")) S.jitter = number(key, value);
        else if (!strcmp(key, "loss")) S.loss = number(key, value);
        else if (!strcmp(key, "duplicate")) S.duplicate = number(key, value);
        else if (!strcmp(key, "reorder")) S.reorder = number(key, value);
        else if (!strcmp(key, "reorder-delay")) S.reorder_delay = number(key, value);
        else if (!strcmp(key, "corrupt")) S.corrupt = number(key, value);
        else if (!strcmp(key, "seed")) S.seed = (unsigned long long)strtoll(value, NULL, 10);
        else if (!strcmp(key, "force-vr"))
            vr_list(key, value, S.force_vr, MVP_COMMAND_CHANNELS, MVP_COMMAND_CHANNELS), have_force = 1;
        else if (!strcmp(key, "sensor-vr"))    /* sensorAccel[1..] as far as the plant has them */
            S.n_sensor_vrs = vr_list(key, value, S.sensor_vr, MVP_MIN_SENSORS, MVP_MAX_SENSORS), have_sensors = 1;
        else if (!strcmp(key, "platform-vr"))
            vr_list(key, value, S.platform_vr, MVP_PLATFORM_CHANNELS, MVP_PLATFORM_CHANNELS), have_platform = 1;
        else if (!strcmp(key, "n-sensors")) {  /* integer:VR or real:VR */
            char *colon = strchr(value, ':');
            if (!colon || (strncmp(value, "integer:", 8) && strncmp(value, "real:", 5)))
                fail("argument --n-sensors: expected integer:VR or real:VR, got '%s'", value);
            S.n_sensors_type = value[0] == 'i' ? 'i' : 'r';
            S.n_sensors_vr = (unsigned int)number(key, colon + 1);
        } else if (!strcmp(key, "given-parameters")) S.given_parameters = value;
        else if (!strcmp(key, "set-real") || !strcmp(key, "set-integer") || !strcmp(key, "set-boolean")) {
            if (S.n_params == MAX_PARAMS) fail("argument --%s: more than %d parameters", key, MAX_PARAMS);
            char *eq = strchr(value, ':');
            if (!eq) fail("argument --%s: expected VR:VALUE, got '%s'", key, value);
            *eq++ = '\0';
            S.param_vr[S.n_params] = (unsigned int)number(key, value);
            S.param_value[S.n_params] = number(key, eq);
            S.param_type[S.n_params] = key[4] == 'r' ? 'r' : key[4] == 'i' ? 'i' : 'b';
            S.n_params++;
        } else fail("unknown option --%s", key);
    }
    if (S.fd < 0 || !S.library || !S.guid || !have_force || !have_sensors || !have_platform || S.mode < 0)
        fail("--fd, --library, --guid, --force-vr, --sensor-vr, --platform-vr and --mode (lockstep or realtime) are "
             "required (this program is started by `python -m mvp rig`)");
    if (!(S.sample_period > 0) || !(S.realtime_factor > 0) || !(S.watchdog > 0))
        fail("invalid settings (sample period, real-time factor or watchdog)");
    /* the frame's limits (frame.h) for a six-accelerometer plant; one with more sends fewer samples a frame */
    int most = MVP_FRAME_MAX_VALUES / MVP_SENSOR_CHANNELS_MIN;
    if (most > MVP_FRAME_MAX_SAMPLES) most = MVP_FRAME_MAX_SAMPLES;
    if (S.max_samples_per_frame < 1 || S.max_samples_per_frame > most)
        fail("argument --max-samples-per-frame: expected an integer in [1, %d], got '%d'", most, S.max_samples_per_frame);
    if (S.sensor_frame_samples < 0 || S.sensor_frame_samples > most)
        fail("argument --sensor-frame-samples: expected an integer in [0, %d], got '%d'", most, S.sensor_frame_samples);
}

int main(int argc, char **argv)
{
    atexit(remove_extracted_plant);          /* also when an option is refused */
    parse(argc, argv);
    signal(SIGPIPE, SIG_IGN);
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGTERM, &sa, NULL);
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGHUP, &sa, NULL);
    prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);      /* wake-ups on time (50 us of slack by default) */
    if (S.rt_priority > 0) {                     /* opt-in (MVP_RT_PRIORITY): as a rig computer would run */
        struct sched_param sp = {.sched_priority = S.rt_priority};
        if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
            say("warning: cannot run under SCHED_FIFO at priority %d (%s); running at the normal priority",
                S.rt_priority, strerror(errno));
    }
    int flags = fcntl(S.fd, F_GETFL, 0);
    if (flags < 0 || fcntl(S.fd, F_SETFL, flags | O_NONBLOCK) < 0) fail("argument --fd: %d is not an open socket", S.fd);
    plant_load();
    if (plant_start(0.0, NULL))
        fail("argument --param: %s refused its parameters (%s) in initialisation: %s", plant_name(),
             S.given_parameters && *S.given_parameters ? S.given_parameters : "none", P.error);
    plant_channels();
    plant_stop();
    double ts_wall = S.sample_period / S.realtime_factor;
    ts_wall_ns = ts_wall * 1e9;
    block_samples = S.sensor_frame_samples ? S.sensor_frame_samples : (int)lrint(1e-3 / ts_wall);
    if (block_samples < 1) block_samples = 1;
    if (block_samples > S.frame_samples) block_samples = S.frame_samples;
    if (S.remove_dir && !has_resources()) {      /* the library stays mapped: nothing is left behind, */
        remove_extracted_plant();                 /* even if this process is killed */
        S.remove_dir = NULL;
    }

    say("listening on %s:%d (%s, Ts = %g s, plant %s, %d accelerometers)", S.host ? S.host : "port",
        S.port, S.mode == MVP_MODE_LOCKSTEP ? "lockstep" : "realtime", S.sample_period, S.label, S.n_sensors);
    if (S.ready_file) {
        char tmp[4096];
        snprintf(tmp, sizeof tmp, "%s.tmp", S.ready_file);
        FILE *f = fopen(tmp, "w");
        if (!f) fail("argument --ready-file: cannot write %s", S.ready_file);
        fprintf(f, "%d %d\n", S.port, S.n_sensors);      /* the port, then the plant's accelerometers */
        fclose(f);
        rename(tmp, S.ready_file);
    }
    serve();
    write_drive_log();
    plant_stop();
    close(S.fd);
    return 0;
}
