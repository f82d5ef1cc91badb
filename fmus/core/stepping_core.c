/* stepping_core.c - the master's hot loop in C (see stepping_core.h and README.md).
 *
 * Read top-down: the clock, the noise and ADC, the timing log, then the two
 * couplings (Gauss-Seidel, plant first; Jacobi): the fmpy master's one loop.
 * The tests' reference loop in Python (tests/oracles/python_loop.py) makes the
 * same calls in the same order; tests/test_core.py compares the two bit for bit.
 *
 * Compiled with -ffp-contract=off (CMakeLists.txt): `clean * inv + noise`
 * must be a multiplication then an addition, as in Python, never a fused
 * multiply-add, or the ADC codes could differ in the last bit.
 */
#define _POSIX_C_SOURCE 200809L

#include "stepping_core.h"

#include <errno.h>
#include <math.h>
#include <string.h>
#include <time.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif

size_t mvp_core_size(void) { return sizeof(mvp_core); }
int mvp_core_abi(void) { return MVP_CORE_ABI; }

/* ---- the clock ------------------------------------------------------------ */

int64_t mvp_core_now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

double mvp_core_clock_cost_ns(int reads)
{
    if (reads < 1) reads = 1;
    int64_t t0 = mvp_core_now_ns(), t = t0;
    for (int i = 0; i < reads; i++) t = mvp_core_now_ns();
    return (double)(t - t0) / reads;
}

static void sleep_until_ns(int64_t when)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(when / 1000000000);
    ts.tv_nsec = (long)(when % 1000000000);
    /* a signal (Ctrl-C) interrupts the sleep: sleep on; the master sees the
     * signal when this block returns, at most a block later */
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR) {
    }
}

/* The kernel's timer slack (50 us by default on Linux) delays every wake-up
 * by up to that much: half a 100 us period. A paced block asks for the
 * least slack and puts the thread's own back at its end. Returns the old one. */
static long tighten_timer_slack(void)
{
#ifdef __linux__
    long old = prctl(PR_GET_TIMERSLACK, 0, 0, 0, 0);
    if (old > 1) prctl(PR_SET_TIMERSLACK, 1UL, 0, 0, 0);
    return old;
#else
    return -1;
#endif
}

static void restore_timer_slack(long old)
{
#ifdef __linux__
    if (old > 1) prctl(PR_SET_TIMERSLACK, (unsigned long)old, 0, 0, 0);
#else
    (void)old;
#endif
}

/* ---- noise and ADC: AccelerometerNoise.apply_at, operation for operation --- */

/* 0, or MVP_CORE_NOT_FINITE with *which = 0 (NaN) or 1 (infinity): Python's
 * round() raises then (ValueError, OverflowError), so does the master. */
static int apply_noise(mvp_core *c, int *which)
{
    const double *noise = c->noise_values + c->noise_next;
    const double *clean = c->bus + c->sensor_col;
    double *out = c->bus + c->input_col;
    const double inv = c->inv_lsb;
    c->noise_next += c->channels;
    if (c->quantise) {
        const double lsb = c->lsb, lo = c->code_min, hi = c->code_max;
        for (int64_t i = 0; i < c->channels; i++) {
            double x = clean[i] * inv + noise[i];
            if (!isfinite(x)) {
                *which = isnan(x) ? 0 : 1;
                return MVP_CORE_NOT_FINITE;
            }
            double code = rint(x);           /* round half to even (FE_TONEAREST), like round() */
            if (code > hi || code < lo) {
                code = code > hi ? hi : lo;
                c->clipped++;
            }
            out[i] = (code + 0.0) * lsb;    /* + 0.0: rint(-0.3) is -0.0, round(-0.3) * lsb is +0.0 */
        }
    } else {
        for (int64_t i = 0; i < c->channels; i++) out[i] = clean[i] * inv + noise[i];
    }
    return 0;
}

/* ---- the timing log ------------------------------------------------------- */

const int64_t *mvp_core_bin_edges_ns(void) { return MVP_LATENESS_EDGES_NS; }

static void log_lateness(mvp_core *c, int64_t k, int64_t lateness)
{
    mvp_core_timing *t = &c->timing;
    t->steps++;
    t->histogram[mvp_lateness_bin(lateness)]++;
    if (lateness > c->period_ns) t->late_steps++;
    if (t->steps == 1 || lateness > t->worst_lateness_ns) {
        t->worst_lateness_ns = lateness;
        t->worst_lateness_step = k;
    }
    t->last_lateness_ns = lateness;
    if (c->lateness_us && k >= 0 && k < c->lateness_len) c->lateness_us[k] = (float)(lateness * 1e-3);
}

/* Before step k. MVP_PACE_SLEEP: sleep until its release time, epoch + (k - epoch_step)
 * periods, and log how late it starts. Missed deadlines are never made up by dropping a
 * step: a step released late starts at once, and the following ones run back to back
 * until the schedule is met again (their lateness shrinks by one period minus a step's
 * work each). Returns the release time (MVP_PACE_MEASURE: 0, see finish_step). */
static int64_t release_step(mvp_core *c, int64_t k, int64_t *started)
{
    int64_t now = mvp_core_now_ns();
    *started = now;
    if (c->pace != MVP_PACE_SLEEP) return 0;
    if (!c->epoch_set) {
        c->epoch_ns = now;
        c->epoch_step = k;
        c->epoch_set = 1;
    }
    int64_t release = c->epoch_ns + (k - c->epoch_step) * c->period_ns;
    if (now < release) {
        sleep_until_ns(release);
        int64_t woke = mvp_core_now_ns();
        c->timing.sleeps++;
        c->timing.sleep_ns += woke - now;
        now = woke;
        *started = now;
    }
    log_lateness(c, k, now - release);
    return release;
}

/* After step k. MVP_PACE_SLEEP: a missed deadline when it ends more than deadline_ns
 * after its release. MVP_PACE_MEASURE (something else paces the loop, a real-time rig
 * whose samples the plant's doStep waits for): step k cannot end before sample k exists,
 * (k + 1 - epoch_step) periods after the rig's clock started; the epoch is the earliest
 * start of that clock the steps are consistent with (moved back whenever a step ends
 * earlier than the schedule allows), and the lateness is how long after that schedule
 * the step ended: how far behind the rig's clock the master runs. A step later than
 * deadline_ns (the command lead) is a missed deadline: its command reaches the rig late. */
static void finish_step(mvp_core *c, int64_t k, int64_t release, int64_t started)
{
    int64_t now = mvp_core_now_ns();
    mvp_core_timing *t = &c->timing;
    int64_t deadline = c->deadline_ns > 0 ? c->deadline_ns : c->period_ns;
    if (c->pace == MVP_PACE_MEASURE) {
        if (!c->epoch_set) c->epoch_step = k;
        int64_t schedule = (k + 1 - c->epoch_step) * c->period_ns;
        if (!c->epoch_set || now - schedule < c->epoch_ns) {
            c->epoch_ns = now - schedule;
            c->epoch_set = 1;
        }
        int64_t lateness = now - (c->epoch_ns + schedule);
        log_lateness(c, k, lateness);
        if (lateness > deadline) t->missed_deadlines++;
    } else if (now > release + deadline) {
        t->missed_deadlines++;
    }
    if (now - started > t->longest_step_ns) {
        t->longest_step_ns = now - started;
        t->longest_step = k;
    }
}

/* ---- FMI calls, with their status checked (and timed when profiling) ------ */

#define FAIL(stage_, call_, status_)          \
    do {                                      \
        c->stop = MVP_CORE_FMI_ERROR;         \
        c->stop_stage = (stage_);             \
        c->stop_call = (call_);               \
        c->stop_status = (status_);           \
        c->stop_step = k;                     \
        return k;                             \
    } while (0)

static inline int set_inputs(mvp_core *c, const mvp_core_stage *s)
{
    if (!c->profile) return s->set_real(s->component, s->in_vr, (size_t)s->n_in, c->bus + s->in_col);
    int64_t t0 = mvp_core_now_ns();
    int st = s->set_real(s->component, s->in_vr, (size_t)s->n_in, c->bus + s->in_col);
    c->prof.exchange_ns += mvp_core_now_ns() - t0;
    return st;
}

static inline int get_outputs(mvp_core *c, const mvp_core_stage *s)
{
    if (!c->profile) return s->get_real(s->component, s->out_vr, (size_t)s->n_out, c->bus + s->out_col);
    int64_t t0 = mvp_core_now_ns();
    int st = s->get_real(s->component, s->out_vr, (size_t)s->n_out, c->bus + s->out_col);
    c->prof.exchange_ns += mvp_core_now_ns() - t0;
    return st;
}

static inline int do_step(mvp_core *c, int which, double t)
{
    const mvp_core_stage *s = &c->stage[which];
    if (!c->profile) return s->do_step(s->component, t, c->h, 1);
    int64_t t0 = mvp_core_now_ns();
    int st = s->do_step(s->component, t, c->h, 1);
    c->prof.do_step_ns[which] += mvp_core_now_ns() - t0;
    return st;
}

static inline int poll_status(mvp_core *c)
{
    void *comp = c->stage[1].component;
    if (!c->profile) return c->get_integer(comp, c->status_vr, (size_t)c->n_status, c->status);
    int64_t t0 = mvp_core_now_ns();
    int st = c->get_integer(comp, c->status_vr, (size_t)c->n_status, c->status);
    c->prof.exchange_ns += mvp_core_now_ns() - t0;
    return st;
}

static inline int status_moved(const mvp_core *c)
{
    for (int64_t i = 0; i < c->n_status; i++)
        if (c->status[i] != c->last[i]) return 1;
    return 0;
}

/* ---- the loop ------------------------------------------------------------- */

static int64_t run_steps(mvp_core *c, int64_t k0, int64_t k1, double *rows)
{
    c->stop = MVP_CORE_BLOCK_END;
    c->stop_stage = c->stop_call = c->stop_status = 0;
    c->stop_step = k0;
    if (k1 < k0 || rows == NULL || c->bus == NULL || c->n_status < 1 || c->n_status > 4 ||
        (c->noise && c->noise_len - c->noise_next < (k1 - k0) * c->channels)) {
        c->stop = MVP_CORE_BAD_CALL;
        return k0;
    }
    const mvp_core_stage *plant = &c->stage[0], *ctrl = &c->stage[1];
    const size_t row_bytes = (size_t)c->width * sizeof(double);
    const int pacing = c->pace != MVP_PACE_OFF;
    int64_t release = 0, started = 0;
    int st, which = 0;
    int64_t k = k0;
    double *row = rows;

    if (!c->jacobi) {
        /* Gauss-Seidel, plant first: the plant steps t_k -> t_k+1 holding F(t_k); the
         * controller's tick at t_k+1 reads the accelerometers at t_k+1 (through the noise)
         * and writes F(t_k+1). Before step k the bus is log row k. */
        for (; k < k1; k++, row += c->width) {
            if (pacing) release = release_step(c, k, &started);
            double t = (double)k * c->h;
            memcpy(row, c->bus, row_bytes);                            /* log[k] = bus */
            if ((st = set_inputs(c, plant)) > 1) FAIL(0, MVP_CORE_SET_REAL, st);
            if ((st = do_step(c, 0, t)) > 1) FAIL(0, MVP_CORE_DO_STEP, st);
            if ((st = get_outputs(c, plant)) > 1) FAIL(0, MVP_CORE_GET_REAL, st);
            if (c->noise && apply_noise(c, &which)) {
                c->stop = MVP_CORE_NOT_FINITE;
                c->stop_status = which;
                c->stop_step = k;
                return k;
            }
            if ((st = set_inputs(c, ctrl)) > 1) FAIL(1, MVP_CORE_SET_REAL, st);
            if ((st = do_step(c, 1, t)) > 1) FAIL(1, MVP_CORE_DO_STEP, st);
            if ((st = get_outputs(c, ctrl)) > 1) FAIL(1, MVP_CORE_GET_REAL, st);
            if ((st = poll_status(c)) > 1) FAIL(1, MVP_CORE_GET_INTEGER, st);
            if (pacing) finish_step(c, k, release, started);
            if (status_moved(c)) {
                c->stop = MVP_CORE_STATUS;
                c->stop_step = k;
                return k + 1;
            }
        }
        return k1;
    }

    /* Jacobi: both FMUs step from the outputs at t_k (the controller's tick at t_k+1
     * reads the sample of t_k: one sample of delay). */
    for (; k < k1; k++, row += c->width) {
        if (pacing) release = release_step(c, k, &started);
        double t = (double)k * c->h;
        if (c->noise && apply_noise(c, &which)) {
            c->stop = MVP_CORE_NOT_FINITE;
            c->stop_status = which;
            c->stop_step = k;
            return k;
        }
        memcpy(row, c->bus, row_bytes);                                /* log[k] = bus */
        if ((st = set_inputs(c, plant)) > 1) FAIL(0, MVP_CORE_SET_REAL, st);
        if ((st = set_inputs(c, ctrl)) > 1) FAIL(1, MVP_CORE_SET_REAL, st);
        if ((st = do_step(c, 0, t)) > 1) FAIL(0, MVP_CORE_DO_STEP, st);
        if ((st = do_step(c, 1, t)) > 1) FAIL(1, MVP_CORE_DO_STEP, st);
        if ((st = get_outputs(c, plant)) > 1) FAIL(0, MVP_CORE_GET_REAL, st);
        if ((st = get_outputs(c, ctrl)) > 1) FAIL(1, MVP_CORE_GET_REAL, st);
        if ((st = poll_status(c)) > 1) FAIL(1, MVP_CORE_GET_INTEGER, st);
        if (pacing) finish_step(c, k, release, started);
        if (status_moved(c)) {
            c->stop = MVP_CORE_STATUS;
            c->stop_step = k;
            return k + 1;
        }
    }
    return k1;
}

int64_t mvp_core_run(mvp_core *c, int64_t k0, int64_t k1, double *rows)
{
    if (c->pace != MVP_PACE_SLEEP) return run_steps(c, k0, k1, rows);
    long slack = tighten_timer_slack();
    int64_t k = run_steps(c, k0, k1, rows);
    restore_timer_slack(slack);
    return k;
}

/* ---- FMI functions that do nothing (the benchmark times the loop alone with them) ---- */

int mvp_core_null_set_real(void *component, const unsigned int *vr, size_t n, const double *value)
{
    (void)component, (void)vr, (void)n, (void)value;
    return 0;
}

int mvp_core_null_get_real(void *component, const unsigned int *vr, size_t n, double *value)
{
    (void)component, (void)vr, (void)n, (void)value;
    return 0;
}

int mvp_core_null_get_integer(void *component, const unsigned int *vr, size_t n, int *value)
{
    (void)component, (void)vr, (void)n, (void)value;
    return 0;
}

int mvp_core_null_do_step(void *component, double t, double h, int no_set_fmu_state_prior)
{
    (void)component, (void)t, (void)h, (void)no_set_fmu_state_prior;
    return 0;
}
