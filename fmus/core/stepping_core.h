/* stepping_core.h - the master's hot loop in C: plant + controller FMUs, the
 * accelerometer noise and ADC, the log, and real-time pacing (README.md here).
 *
 * The Python master (python/mvp/cosim/fmpy_master.py; its loop
 * python/mvp/cosim/stepping.py, through the binding python/mvp/cosim/core.py)
 * loads and initialises the FMUs, lays out the bus (one float64 row of the
 * log, columns LOG_COLUMNS), draws the noise and hands
 * this core everything by pointer: the FMI functions of each FMU's shared
 * library, the components, the value references, the bus, the log rows, the
 * noise values. mvp_core_run() then steps until the block end, a change of
 * the controller's status outputs, or an FMI error, and returns to Python,
 * which keeps orchestrating (status watch, records, the end of the run).
 *
 * Each step makes exactly the calls of the tests' Python reference loop
 * (tests/oracles/python_loop.py), in the same order, with the same arguments,
 * and the same float operations on the noise as python/mvp/noise.py, so that
 * a run is bit for bit the reference's.
 *
 * No allocation, no global state; the FMUs' own callbacks (their logger)
 * run on the calling thread.
 */
#ifndef MVP_STEPPING_CORE_H
#define MVP_STEPPING_CORE_H

#include <stddef.h>
#include <stdint.h>

#include "lateness.h"

/* Bumped whenever mvp_core changes; core.py checks it and the struct's size. */
#define MVP_CORE_ABI 5

/* The FMI 2.0 functions the core calls (fmi2Component is a void *, fmi2Status an int,
 * fmi2ValueReference an unsigned int, fmi2Boolean an int). */
typedef int (*mvp_fmi2_set_real)(void *component, const unsigned int *vr, size_t n, const double *value);
typedef int (*mvp_fmi2_get_real)(void *component, const unsigned int *vr, size_t n, double *value);
typedef int (*mvp_fmi2_get_integer)(void *component, const unsigned int *vr, size_t n, int *value);
typedef int (*mvp_fmi2_do_step)(void *component, double t, double h, int no_set_fmu_state_prior);

/* One FMU of the loop: it reads its inputs from bus[in_col ..] and writes its
 * outputs to bus[out_col ..]. */
typedef struct {
    void *component;
    mvp_fmi2_set_real set_real;
    mvp_fmi2_get_real get_real;
    mvp_fmi2_do_step do_step;
    const unsigned int *in_vr;
    int64_t n_in;
    int64_t in_col;
    const unsigned int *out_vr;
    int64_t n_out;
    int64_t out_col;
} mvp_core_stage;

/* Why mvp_core_run returned (mvp_core.stop). */
enum mvp_core_stop {
    MVP_CORE_BLOCK_END = 0,      /* every step of the block was taken */
    MVP_CORE_STATUS = 1,         /* the controller's status outputs moved away from `last` */
    MVP_CORE_FMI_ERROR = 2,      /* an FMI call returned Discard, Error or Fatal (stop_*) */
    MVP_CORE_NOT_FINITE = 3,     /* the ADC was given a NaN (stop_status 0) or an infinity (1) */
    MVP_CORE_BAD_CALL = 4        /* the arguments cannot be right (too little noise, no rows) */
};

/* Which FMI call failed (mvp_core.stop_call). */
enum mvp_core_call {
    MVP_CORE_SET_REAL = 1, MVP_CORE_DO_STEP = 2, MVP_CORE_GET_REAL = 3, MVP_CORE_GET_INTEGER = 4
};

/* Real-time pacing (mvp_core.pace). */
enum mvp_core_pace {
    MVP_PACE_OFF = 0,            /* as fast as possible, no clock read */
    MVP_PACE_MEASURE = 1,        /* no sleeping (something else paces, e.g. a real-time rig): timing log only,
                                    lateness measured at each step's end against that clock (stepping_core.c) */
    MVP_PACE_SLEEP = 2           /* sleep until each step's release time (absolute deadlines) */
};

/* Lateness histogram: the bins of lateness.h (shared with the rig emulator). */
#define MVP_CORE_LATENESS_BINS MVP_LATENESS_BINS

/* The timing log of paced (or measured) steps. Times in ns of CLOCK_MONOTONIC. */
typedef struct {
    int64_t steps;                 /* steps timed */
    int64_t late_steps;            /* lateness above one period */
    int64_t missed_deadlines;      /* sleep: ended more than deadline_ns after their release;
                                      measure: lateness above deadline_ns */
    int64_t sleeps;                /* clock_nanosleep calls */
    int64_t sleep_ns;              /* total time asleep */
    int64_t worst_lateness_ns;     /* the worst stall: largest lateness of any step */
    int64_t worst_lateness_step;
    int64_t longest_step_ns;       /* the longest single step (its FMI calls and the rest) */
    int64_t longest_step;
    int64_t last_lateness_ns;      /* of the last step timed */
    int64_t histogram[MVP_CORE_LATENESS_BINS];
} mvp_core_timing;

/* Profiling of the FMI calls (mvp_core.profile != 0): ns per kind of call. */
typedef struct {
    int64_t do_step_ns[2];         /* plant, controller */
    int64_t exchange_ns;           /* fmi2SetReal, fmi2GetReal, fmi2GetInteger */
} mvp_core_profile;

typedef struct {
    int32_t abi;                   /* MVP_CORE_ABI */
    int32_t jacobi;                /* 0 Gauss-Seidel (plant first), 1 Jacobi */
    double h;                      /* communication step (s) */
    double *bus;                   /* one log row: the signals between the FMUs */
    int64_t width;                 /* doubles per row */
    mvp_core_stage stage[2];       /* 0 the plant, 1 the controller */

    /* the controller's status outputs (iteration, state, acquisitions) */
    mvp_fmi2_get_integer get_integer;
    const unsigned int *status_vr;
    int64_t n_status;              /* at most 4 */
    int *status;                   /* written by fmi2GetInteger after every step */
    int last[4];                   /* the status last seen by the master */

    /* accelerometer noise and ADC between the plant's sensorAccel and the controller, on the
     * `channels` in use (the plant's nSensors); the bus's other input channels are left alone (0) */
    int32_t noise;                 /* 0: the controller reads the plant's slice */
    int32_t quantise;              /* an ADC (adc_bits > 0) */
    int64_t channels;
    int64_t sensor_col, input_col; /* bus columns: clean in, noisy out */
    double inv_lsb, lsb;           /* 1 / step and step; 1 and 1 without an ADC */
    double code_min, code_max;     /* ADC range in steps */
    const double *noise_values;    /* pre-drawn normal values, already scaled to ADC steps */
    int64_t noise_len, noise_next; /* values available, next to use */
    int64_t clipped;               /* channel samples the ADC clipped (accumulates) */

    /* real-time pacing */
    int32_t pace;                  /* enum mvp_core_pace */
    int32_t profile;               /* time every FMI call (mvp_core_profile) */
    int64_t period_ns;             /* wall-clock ns per step (h / realtime factor) */
    int64_t deadline_ns;           /* sleep: a step must end this long after its release (0: one period);
                                      measure: this long after its sample (the rig's command lead) */
    int64_t epoch_ns;              /* release time of step epoch_step; set at the first timed step */
    int64_t epoch_step;
    int32_t epoch_set;
    int32_t pad0;
    mvp_core_timing timing;
    float *lateness_us;            /* optional (NULL): lateness of step k in us at [k], k < lateness_len */
    int64_t lateness_len;
    mvp_core_profile prof;

    /* what ended the last mvp_core_run */
    int32_t stop;                  /* enum mvp_core_stop */
    int32_t stop_stage;            /* 0 plant, 1 controller */
    int32_t stop_call;             /* enum mvp_core_call */
    int32_t stop_status;           /* the FMI status */
    int64_t stop_step;             /* the step in which it happened */
} mvp_core;

/* sizeof(mvp_core), for the binding's check. */
size_t mvp_core_size(void);
int mvp_core_abi(void);

/* The lateness histogram's bin edges (ns), MVP_CORE_LATENESS_BINS - 1 of them. */
const int64_t *mvp_core_bin_edges_ns(void);

/* Steps k0 .. k1 - 1. Log row k (the bus before step k) is written to
 * rows + (k - k0) * width. Returns the number of the next step to take: k1 at
 * the block end, k + 1 when step k moved the status, k when step k failed
 * (core->stop says which). */
int64_t mvp_core_run(mvp_core *core, int64_t k0, int64_t k1, double *rows);

/* Monotonic clock (ns), the one pacing uses. */
int64_t mvp_core_now_ns(void);

/* The mean cost (ns) of one clock read, over `reads` reads: what profiling adds to
 * each timed call (the benchmark subtracts it). */
double mvp_core_clock_cost_ns(int reads);

/* FMI functions that do nothing and return fmi2OK (the benchmark times the loop alone). */
int mvp_core_null_set_real(void *component, const unsigned int *vr, size_t n, const double *value);
int mvp_core_null_get_real(void *component, const unsigned int *vr, size_t n, double *value);
int mvp_core_null_get_integer(void *component, const unsigned int *vr, size_t n, int *value);
int mvp_core_null_do_step(void *component, double t, double h, int no_set_fmu_state_prior);

#endif
