/* An exponential (ETD) Co-Simulation step for Rumoca's fmi2 model.c (fmus/runtime/README.md,
   "The exponential Co-Simulation step").

   mvp.fmu.export inserts this file into the generated model.c of the plants that opt in
   (EXPONENTIAL_STEP_MODELS) and calls mvp_exponential_step from fmi2DoStep instead of
   integrate_dopri5. It uses only the generated code's generic names (ModelInstance with its
   y / p / derivative arrays, STATE_LEN, Y_LEN, evaluate_derivatives, settle_assertion_event and
   the value-reference table), nothing of a particular model.

   The state equation dy/dt = f(y, u) is split as A y + B u + g(y, u), with A and B the Jacobians
   at the state of fmi2ExitInitializationMode with the inputs at 0 (central differences of
   evaluate_derivatives, again when a tunable parameter changes). With the inputs held over the
   step (zero-order hold) and g extrapolated linearly from the last two steps (exponential
   Adams-Bashforth 2, Cox & Matthews 2002):

       y+ = Phi y + Gamma1 (B u + g_n) + Gamma2 (g_n - g_{n-1}) / h
          = y + Gamma1 f_n + Gamma2 (g_n - g_{n-1}) / h          (Gamma1 A = Phi - I)

   Phi = e^{Ah}, Gamma1 = int_0^h e^{A(h-s)} ds, Gamma2 = int_0^h e^{A(h-s)} s ds. The second
   form needs one product less (no Phi, no Gamma1 B) and keeps a rest state exactly at rest.
   The first step (and the first after a step-size or parameter change) is exponential Euler,
   g_{n-1} = g_n. One evaluation of f per step; the linear part is exact.

   Compiled alone with -DMVP_ETD_MATRICES_ONLY (and -DMVP_ETD_API= to export it) it is just
   mvp_etd_matrices, which tests/test_exponential_step.py checks against scipy.linalg.expm. */

#ifndef MVP_ETD_API
#define MVP_ETD_API static
#endif

#include <math.h>
#include <stddef.h>
#include <string.h>

/* c = a b, n x n, row major; c may alias neither. The i-k-j order streams rows (vectorises). */
static void mvp_etd_multiply(size_t n, const double* a, const double* b, double* c) {
    memset(c, 0, n * n * sizeof(double));
    for (size_t i = 0; i < n; ++i)
        for (size_t k = 0; k < n; ++k) {
            const double aik = a[i * n + k];
            if (aik == 0.0) continue;
            for (size_t j = 0; j < n; ++j) c[i * n + j] += aik * b[k * n + j];
        }
}

/* Diagonal similarity d^-1 a d with powers of two (exact): balances each row's and column's
   off-diagonal 1-norm (Parlett & Reinsch). A state in micrometres beside one in metres per second
   squared makes entries of 1e16 beside entries of 1; balanced, the scaling and squaring needs
   ~10 squarings instead of ~40 and keeps its accuracy relative to the balanced norm. */
static void mvp_etd_balance(size_t n, double* a, double* d) {
    for (size_t i = 0; i < n; ++i) d[i] = 1.0;
    for (int pass = 0; pass < 100; ++pass) {
        int changed = 0;
        for (size_t i = 0; i < n; ++i) {
            double column = 0.0, row = 0.0;
            for (size_t j = 0; j < n; ++j)
                if (j != i) { column += fabs(a[j * n + i]); row += fabs(a[i * n + j]); }
            if (column == 0.0 || row == 0.0 || !isfinite(column) || !isfinite(row)) continue;
            /* column * f + row / f is least at f = sqrt(row / column): the nearest power of two */
            const double f = ldexp(1.0, (int) lround(0.5 * log2(row / column)));
            if (f == 1.0 || column * f + row / f >= 0.95 * (column + row)) continue;
            for (size_t j = 0; j < n; ++j) { a[j * n + i] *= f; a[i * n + j] /= f; }
            d[i] *= f;
            changed = 1;
        }
        if (!changed) break;
    }
}

/* Phi = e^{Ah}, Gamma1 = h phi1(Ah), Gamma2 = h^2 phi2(Ah) (phi1(X) = sum X^k/(k+1)!,
   phi2(X) = sum X^k/(k+2)!), each n x n row major: balanced, then a Taylor series of phi2 at
   h / 2^s with ||A h / 2^s||_1 <= 1/2 (14 terms: the remainder is below 1e-19 of phi2),
   phi1 = I + X phi2, phi0 = I + X phi1, then s doublings:
       Phi_2h = Phi^2, Gamma1_2h = Gamma1 + Phi Gamma1, Gamma2_2h = Phi Gamma2 + h Gamma1 + Gamma2.
   work: 4 n^2 + n doubles. Returns 0, or -1 when A h is not finite. */
MVP_ETD_API int mvp_etd_matrices(size_t n, const double* a, double h, double* phi, double* gamma1,
                                 double* gamma2, double* work) {
    enum { TAYLOR_TERMS = 14 };
    const size_t nn = n * n;
    double* x = work;
    double* t = work + nn;
    double* u = work + 2 * nn;
    double* v = work + 3 * nn;
    double* d = work + 4 * nn;
    memcpy(x, a, nn * sizeof(double));
    mvp_etd_balance(n, x, d);
    double norm = 0.0;
    for (size_t j = 0; j < n; ++j) {
        double column = 0.0;
        for (size_t i = 0; i < n; ++i) column += fabs(x[i * n + j]);
        norm = fmax(norm, column);
    }
    norm *= fabs(h);
    if (!isfinite(norm)) return -1;
    int squarings = 0;
    while (ldexp(norm, -squarings) > 0.5) ++squarings;
    const double h0 = ldexp(h, -squarings);
    for (size_t k = 0; k < nn; ++k) x[k] *= h0;
    /* phi2 by Horner: t = I + X t / (k + 2), k = TAYLOR_TERMS .. 1, then phi2 = t / 2 */
    memset(t, 0, nn * sizeof(double));
    for (size_t i = 0; i < n; ++i) t[i * n + i] = 1.0;
    for (int k = TAYLOR_TERMS; k >= 1; --k) {
        mvp_etd_multiply(n, x, t, u);
        for (size_t q = 0; q < nn; ++q) t[q] = u[q] / (k + 2);
        for (size_t i = 0; i < n; ++i) t[i * n + i] += 1.0;
    }
    for (size_t q = 0; q < nn; ++q) gamma2[q] = 0.5 * t[q];              /* phi2 */
    mvp_etd_multiply(n, x, gamma2, gamma1);                              /* phi1 = I + X phi2 */
    for (size_t i = 0; i < n; ++i) gamma1[i * n + i] += 1.0;
    mvp_etd_multiply(n, x, gamma1, phi);                                 /* phi0 = I + X phi1 */
    for (size_t i = 0; i < n; ++i) phi[i * n + i] += 1.0;
    for (size_t q = 0; q < nn; ++q) { gamma1[q] *= h0; gamma2[q] *= h0 * h0; }
    double step = h0;
    for (int s = 0; s < squarings; ++s) {
        mvp_etd_multiply(n, phi, gamma2, u);
        for (size_t q = 0; q < nn; ++q) gamma2[q] = u[q] + step * gamma1[q] + gamma2[q];
        mvp_etd_multiply(n, phi, gamma1, u);
        for (size_t q = 0; q < nn; ++q) gamma1[q] += u[q];
        mvp_etd_multiply(n, phi, phi, v);
        memcpy(phi, v, nn * sizeof(double));
        step *= 2.0;
    }
    /* back from the balanced coordinates: M_ij d_i / d_j (powers of two: exact) */
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j) {
            const double scale = d[i] / d[j];
            phi[i * n + j] *= scale; gamma1[i * n + j] *= scale; gamma2[i * n + j] *= scale;
        }
    return 0;
}

#ifndef MVP_ETD_MATRICES_ONLY

/* A matrix's nonzero entries column by column (compressed sparse columns): the exact zeros of A
   (a state that does not drive another) and of Gamma1, Gamma2 (one that does not reach it: the
   products of the series and the doublings keep those zeros exact) are skipped, and so is, in a
   step, a column whose factor is exactly 0 (a channel not in use, a switched-off effect: its
   states and derivatives stay 0). For the virtual prototype [A B] has 774 nonzeros and the Gammas
   3756 of 14400, of which about a quarter are in such columns with 6 of 12 channels in use. */
struct MvpEtdJacobianEntry { double value; size_t row; };
struct MvpEtdGammaEntry { double gamma1, gamma2_over_h; size_t row; };

/* The step's data, allocated through the master's allocateMemory at the first
   fmi2ExitInitializationMode of a Co-Simulation instance. */
struct MvpExponentialStep {
    size_t inputs;                           /* Real inputs, in value-reference order */
    const RmcValueReference** input;         /* where each input is stored */
    double step_size;                        /* of the Gammas; 0: none yet */
    int have_history;                        /* g_previous is the last step's g */
    double* jacobian;                        /* [A B]: n x (n + inputs), column major */
    size_t* jacobian_start;                  /* n + inputs + 1: column j's entries */
    struct MvpEtdJacobianEntry* jacobian_entries;
    size_t* gamma_start;                     /* n + 1 */
    struct MvpEtdGammaEntry* gamma_entries;
    double* g_previous;                      /* n */
    double* work;                            /* 8 n^2 + 4 n + inputs: the matrices' or a step's */
};

static double* mvp_etd_input(ModelInstance* m, const RmcValueReference* ref) {
    return ref->column == RMC_COLUMN_Y ? &m->y[ref->index] : &m->p[ref->index];
}

static int mvp_etd_is_input(const RmcValueReference* ref) {
    return ref->access == RMC_ACCESS_INPUT && ref->kind == RMC_KIND_FLOAT64;
}

static void mvp_etd_free(ModelInstance* m) {
    struct MvpExponentialStep* e = m->exponential_step;
    if (!e) return;
    void* blocks[] = {(void*) e->input, e->jacobian, e->jacobian_start, e->jacobian_entries, e->gamma_start,
                      e->gamma_entries};
    for (size_t k = 0; k < sizeof(blocks) / sizeof(blocks[0]); ++k) if (blocks[k]) m->callbacks.freeMemory(blocks[k]);
    m->callbacks.freeMemory(e);
    m->exponential_step = NULL;
}

static fmi2Status mvp_etd_allocate(ModelInstance* m) {
    if (m->exponential_step) return fmi2OK;
    const size_t n = STATE_LEN;
    size_t inputs = 0;
    for (size_t vr = 0; vr < RMC_VALUE_REFERENCES; ++vr) inputs += mvp_etd_is_input(&rmc_value_references[vr]);
    struct MvpExponentialStep* e = m->callbacks.allocateMemory(1, sizeof(*e));
    if (!e) goto no_memory;
    m->exponential_step = e;
    const size_t columns = n + inputs;
    e->input = m->callbacks.allocateMemory(inputs ? inputs : 1, sizeof(*e->input));
    /* the dense [A B], then g_previous and the work space in the same block */
    e->jacobian = m->callbacks.allocateMemory(n * columns + n + 8 * n * n + 4 * n + inputs, sizeof(double));
    e->jacobian_start = m->callbacks.allocateMemory(columns + 1, sizeof(size_t));
    e->jacobian_entries = m->callbacks.allocateMemory(n * columns, sizeof(struct MvpEtdJacobianEntry));
    e->gamma_start = m->callbacks.allocateMemory(n + 1, sizeof(size_t));
    e->gamma_entries = m->callbacks.allocateMemory(n * n, sizeof(struct MvpEtdGammaEntry));
    if (!e->input || !e->jacobian || !e->jacobian_start || !e->jacobian_entries || !e->gamma_start || !e->gamma_entries)
        goto no_memory;
    e->inputs = 0;
    for (size_t vr = 0; vr < RMC_VALUE_REFERENCES; ++vr)
        if (mvp_etd_is_input(&rmc_value_references[vr])) e->input[e->inputs++] = &rmc_value_references[vr];
    e->g_previous = e->jacobian + n * columns;
    e->work = e->g_previous + n;
    e->step_size = 0.0;
    e->have_history = 0;
    return fmi2OK;
no_memory:
    mvp_etd_free(m);
    MVP_LOG_ERROR(m, "fmi2ExitInitializationMode: no memory for the exponential step's matrices (%u states)",
                  (unsigned) n);
    return fmi2Error;
}

/* One column of a central difference: (f(x + dx) - f(x - dx)) / (2 dx) into column, the
   variable x restored. dx = cbrt(eps) max(|x|, 1) (the step per state or input: the usual
   choice for a central difference of a smooth f, and exact for its linear part at any size). */
static fmi2Status mvp_etd_difference(ModelInstance* m, double* x, double* column) {
    const size_t n = STATE_LEN;
    const double x0 = *x;
    const double dx = 6.0554544523933395e-06 * fmax(fabs(x0), 1.0);
    const double up = x0 + dx, down = x0 - dx;
    *x = up;
    if (evaluate_derivatives(m) != fmi2OK) { *x = x0; return fmi2Error; }
    for (size_t i = 0; i < n; ++i) column[i] = m->derivative[i];
    *x = down;
    if (evaluate_derivatives(m) != fmi2OK) { *x = x0; return fmi2Error; }
    for (size_t i = 0; i < n; ++i) column[i] = (column[i] - m->derivative[i]) / (up - down);
    *x = x0;
    return fmi2OK;
}

/* [A B] at the current state with the inputs at 0; every value restored afterwards. */
static fmi2Status mvp_etd_linearise(ModelInstance* m) {
    struct MvpExponentialStep* e = m->exponential_step;
    const size_t n = STATE_LEN, columns = n + e->inputs;
    double saved_y[Y_LEN], saved_derivative[STATE_LEN];
    double* saved_u = e->work;
    memcpy(saved_y, m->y, sizeof(saved_y));
    memcpy(saved_derivative, m->derivative, sizeof(saved_derivative));
    for (size_t k = 0; k < e->inputs; ++k) { saved_u[k] = *mvp_etd_input(m, e->input[k]); *mvp_etd_input(m, e->input[k]) = 0.0; }
    fmi2Status status = fmi2OK;
    for (size_t j = 0; j < columns && status == fmi2OK; ++j)
        status = mvp_etd_difference(m, j < n ? &m->y[j] : mvp_etd_input(m, e->input[j - n]), e->jacobian + j * n);
    for (size_t k = 0; k < e->inputs; ++k) *mvp_etd_input(m, e->input[k]) = saved_u[k];
    memcpy(m->y, saved_y, sizeof(saved_y));
    memcpy(m->derivative, saved_derivative, sizeof(saved_derivative));
    if (status != fmi2OK) return status;
    size_t count = 0;
    for (size_t j = 0; j < columns; ++j) {
        e->jacobian_start[j] = count;
        for (size_t i = 0; i < n; ++i) {
            const double value = e->jacobian[j * n + i];
            if (!isfinite(value)) {
                MVP_LOG_ERROR(m, "exponential step: the Jacobian of the derivatives is not finite (derivative %u by %s %u)",
                              (unsigned) i, j < n ? "state" : "input", (unsigned) (j < n ? j : j - n));
                return fmi2Error;
            }
            if (value != 0.0) { e->jacobian_entries[count].value = value; e->jacobian_entries[count].row = i; ++count; }
        }
    }
    e->jacobian_start[columns] = count;
    e->step_size = 0.0;
    e->have_history = 0;
    return fmi2OK;
}

/* The Gammas for the step h (their nonzeros, column by column), once per step size. */
static fmi2Status mvp_etd_prepare(ModelInstance* m, double h) {
    struct MvpExponentialStep* e = m->exponential_step;
    const size_t n = STATE_LEN, nn = n * n;
    double* a = e->work;                   /* A row major, as mvp_etd_matrices takes it */
    double* phi = a + nn;
    double* gamma1 = phi + nn;
    double* gamma2 = gamma1 + nn;
    for (size_t i = 0; i < n; ++i)
        for (size_t j = 0; j < n; ++j) a[i * n + j] = e->jacobian[j * n + i];
    if (mvp_etd_matrices(n, a, h, phi, gamma1, gamma2, gamma2 + nn) != 0) {
        MVP_LOG_ERROR(m, "exponential step: A h is not finite for the step %g s", h);
        return fmi2Error;
    }
    size_t count = 0;
    for (size_t j = 0; j < n; ++j) {
        e->gamma_start[j] = count;
        for (size_t i = 0; i < n; ++i) {
            const double g1 = gamma1[i * n + j], g2 = gamma2[i * n + j] / h;
            if (!isfinite(g1) || !isfinite(g2)) {
                MVP_LOG_ERROR(m, "exponential step: e^(A h) is not finite for the step %g s", h);
                return fmi2Error;
            }
            if (g1 != 0.0 || g2 != 0.0) {
                e->gamma_entries[count].gamma1 = g1; e->gamma_entries[count].gamma2_over_h = g2;
                e->gamma_entries[count].row = i; ++count;
            }
        }
    }
    e->gamma_start[n] = count;
    e->step_size = h;
    e->have_history = 0;
    return fmi2OK;
}

/* fmi2DoStep's advance from start to start + step with the inputs held. On a status other than
   fmi2OK the caller restores the state; g_previous is committed only after a completed step. */
static fmi2Status mvp_exponential_step(ModelInstance* m, double start, double step) {
    struct MvpExponentialStep* e = m->exponential_step;
    const size_t n = STATE_LEN;
    m->time = start;
    if (m->parameters_dirty && mvp_etd_linearise(m) != fmi2OK) return fmi2Error;
    /* one cached step size: fmpy's summed times and libcosim's integer nanoseconds share it */
    if (!(e->step_size > 0.0) || fabs(step - e->step_size) > 1e-9 * step)
        if (mvp_etd_prepare(m, step) != fmi2OK) return fmi2Error;
    if (evaluate_derivatives(m) != fmi2OK) return fmi2Error;
    double* f = e->work;
    double* g = f + n;
    double* x = g + n;                     /* [y; u] */
    for (size_t i = 0; i < n; ++i) { f[i] = m->derivative[i]; g[i] = f[i]; x[i] = m->y[i]; }
    for (size_t k = 0; k < e->inputs; ++k) x[n + k] = *mvp_etd_input(m, e->input[k]);
    /* g = f - A y - B u */
    for (size_t j = 0; j < n + e->inputs; ++j) {
        const double xj = x[j];
        if (xj == 0.0) continue;
        for (size_t q = e->jacobian_start[j]; q < e->jacobian_start[j + 1]; ++q)
            g[e->jacobian_entries[q].row] -= e->jacobian_entries[q].value * xj;
    }
    /* y+ = y + Gamma1 f + (Gamma2 / h) (g - g_previous), column by column (each state's sum in the
       order of the columns); a term whose factor is exactly 0 adds exactly 0 and is skipped */
    double* next = m->y;
    for (size_t j = 0; j < n; ++j) {
        const double fj = f[j];
        const double dgj = e->have_history ? g[j] - e->g_previous[j] : 0.0;
        const struct MvpEtdGammaEntry* entry = &e->gamma_entries[e->gamma_start[j]];
        const struct MvpEtdGammaEntry* end = &e->gamma_entries[e->gamma_start[j + 1]];
        if (dgj != 0.0)
            for (; entry < end; ++entry) next[entry->row] += entry->gamma1 * fj + entry->gamma2_over_h * dgj;
        else if (fj != 0.0)
            for (; entry < end; ++entry) next[entry->row] += entry->gamma1 * fj;
    }
    for (size_t i = 0; i < n; ++i) if (!isfinite(next[i])) {
        MVP_LOG_ERROR(m, "exponential step: state %u is not finite after the step from %.15g s", (unsigned) i, start);
        return fmi2Discard;
    }
    m->time = start + step;
    const fmi2Status settled = settle_assertion_event(m);
    if (settled != fmi2OK) return settled;
    memcpy(e->g_previous, g, n * sizeof(double));
    e->have_history = 1;
    return fmi2OK;
}

#endif /* MVP_ETD_MATRICES_ONLY */
