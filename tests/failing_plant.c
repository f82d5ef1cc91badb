/* failing_plant.c - a plant FMU (FMI 2.0 Co-Simulation) whose fmi2DoStep fails, for
 * tests/test_rig_failures.py: what the rig emulator does when its plant fails mid-session.
 *
 * The plant interface of the project (legForce[1..6] in, value references 0..5;
 * sensorAccel[1..6] and platformAccel[1..6] out, 6..17, each the index of the last sample
 * stepped) and one parameter, failAtSample (18): the first instance of the process that
 * steps that sample returns fmi2Error, logging why; every later instance steps on (a plant
 * that failed once, as a rig's drive that tripped and was reset). The test builds it with
 * the system's C compiler and zips it with its modelDescription.xml. */
#include <stdlib.h>
#include <string.h>

typedef void (*logger_t)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    logger_t logger;
    void *(*allocate)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(void *, int);
    void *environment;
} callbacks_t;

enum { OK = 0, ERROR = 3, N_FORCES = 6, N_OUTPUTS = 12, FAIL_AT_VR = 18 };

typedef struct {
    callbacks_t cb;
    char name[64];
    double force[N_FORCES], fail_at, time, h;
    long samples;
} plant_t;

static int failed_once;            /* in this process: the first instance to reach failAtSample fails */

void *fmi2Instantiate(const char *name, int type, const char *guid, const char *resources,
                      const callbacks_t *cb, int visible, int logging)
{
    (void)type, (void)guid, (void)resources, (void)visible, (void)logging;
    plant_t *p = calloc(1, sizeof *p);
    if (!p) return NULL;
    p->cb = *cb;
    strncpy(p->name, name, sizeof p->name - 1);
    p->fail_at = 8;
    return p;
}

void fmi2FreeInstance(void *c) { free(c); }
int fmi2SetupExperiment(void *c, int has_tol, double tol, double start, int has_stop, double stop)
{
    (void)has_tol, (void)tol, (void)has_stop, (void)stop;
    ((plant_t *)c)->time = start;
    return OK;
}
int fmi2EnterInitializationMode(void *c) { (void)c; return OK; }
int fmi2ExitInitializationMode(void *c) { (void)c; return OK; }
int fmi2Terminate(void *c) { (void)c; return OK; }

int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *value)
{
    plant_t *p = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < N_FORCES) p->force[vr[i]] = value[i];
        else if (vr[i] == FAIL_AT_VR) p->fail_at = value[i];
        else return ERROR;
    }
    return OK;
}

int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *value)
{
    plant_t *p = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] < N_FORCES) value[i] = p->force[vr[i]];
        else if (vr[i] < N_FORCES + N_OUTPUTS) value[i] = (double)(p->samples - 1 < 0 ? 0 : p->samples - 1);
        else if (vr[i] == FAIL_AT_VR) value[i] = p->fail_at;
        else return ERROR;
    }
    return OK;
}

int fmi2SetInteger(void *c, const unsigned *vr, size_t n, const int *value) { (void)c, (void)vr, (void)value; return n ? ERROR : OK; }
int fmi2GetInteger(void *c, const unsigned *vr, size_t n, int *value) { (void)c, (void)vr, (void)value; return n ? ERROR : OK; }
int fmi2SetBoolean(void *c, const unsigned *vr, size_t n, const int *value) { (void)c, (void)vr, (void)value; return n ? ERROR : OK; }

int fmi2DoStep(void *c, double t, double h, int no_prior)
{
    plant_t *p = c;
    (void)no_prior;
    if (!failed_once && p->samples >= (long)p->fail_at) {
        failed_once = 1;
        p->cb.logger(p->cb.environment, p->name, ERROR, "logStatusError", "the state is not finite");
        return ERROR;
    }
    p->time = t + h;
    p->samples++;
    return OK;
}
