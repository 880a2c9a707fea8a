/* A tiny Model Exchange FMU for the importer's tests: a damped spring driven
 * by one input, FMI 2.0 (compile with -DFMI_VERSION=2) or FMI 3.0
 * (-DFMI_VERSION=3). Written from the standard's function signatures.
 *
 *   states   x_pos_mm (vr 0), x_vel_mm_per_s (vr 1)
 *   der      der(x_pos_mm) = x_vel_mm_per_s                                   (vr 2)
 *            der(x_vel_mm_per_s) = (gain*u_cmd_mm - x_pos_mm - tau_s*x_vel_mm_per_s)
 *                                  / (tau_s*tau_s)                          (vr 3)
 *   params   tau_s (vr 4, start 0.5), gain (vr 5, start 2)
 *   input    u_cmd_mm (vr 6, start 0)
 *   outputs  y_pos_mm = x_pos_mm (vr 7), y_lead_mm = x_pos_mm + tau_s*x_vel_mm_per_s (vr 8)
 *
 * Faults on purpose: u_cmd_mm > 1e6 makes the derivatives call return Error
 * (after logging why); x_pos_mm > 1e6 makes der(x_vel_mm_per_s) NaN.
 * -DOMIT_DERIVATIVES leaves out the derivatives function;
 * -DFAIL_ABOVE_GAIN=g makes the derivatives call return Error for gain > g,
 * -DCRASH_ABOVE_GAIN=g makes it crash (SIGSEGV) for gain > g. */
#include <signal.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define N_VARS 9

typedef struct {
    double v[N_VARS];
    void *env;
    void (*free_memory)(void *);
    const void *callbacks;                           /* FMI 2 */
    void (*log3)(void *, int, const char *, const char *); /* FMI 3 */
} Model;

static void evaluate(Model *m) {
    double tau = m->v[4];
    m->v[2] = m->v[1];
    m->v[3] = (m->v[5] * m->v[6] - m->v[0] - tau * m->v[1]) / (tau * tau);
    if (m->v[0] > 1e6) {
        m->v[3] = NAN;
    }
    m->v[7] = m->v[0];
    m->v[8] = m->v[0] + tau * m->v[1];
}

static void init(Model *m) {
    memset(m->v, 0, sizeof m->v);
    m->v[4] = 0.5;
    m->v[5] = 2.0;
}

/* 0 when the value reference may be set */
static int settable(unsigned vr) { return vr == 0 || vr == 1 || vr == 4 || vr == 5 || vr == 6; }

/* The bodies the two versions' functions share; each returns an FMI status. */
static int set_values(Model *m, const unsigned *vr, size_t n, const double *value) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (!settable(vr[i])) return 3;
        m->v[vr[i]] = value[i];
    }
    return 0;
}
static int get_values(Model *m, const unsigned *vr, size_t n, double *value) {
    size_t i;
    evaluate(m);
    for (i = 0; i < n; i++) {
        if (vr[i] >= N_VARS) return 3;
        value[i] = m->v[vr[i]];
    }
    return 0;
}
static int set_states(Model *m, const double *x, size_t n) {
    if (n != 2) return 3;
    m->v[0] = x[0];
    m->v[1] = x[1];
    return 0;
}
static int get_states(Model *m, double *x, size_t n) {
    if (n != 2) return 3;
    x[0] = m->v[0];
    x[1] = m->v[1];
    return 0;
}
#ifndef OMIT_DERIVATIVES
/* the caller logs why when this returns Error (3) */
static int get_derivatives(Model *m, double *dx, size_t n) {
    if (n != 2 || m->v[6] > 1e6) return 3;
#ifdef FAIL_ABOVE_GAIN
    if (m->v[5] > FAIL_ABOVE_GAIN) return 3;
#endif
#ifdef CRASH_ABOVE_GAIN
    if (m->v[5] > CRASH_ABOVE_GAIN) raise(SIGSEGV);
#endif
    evaluate(m);
    dx[0] = m->v[2];
    dx[1] = m->v[3];
    return 0;
}
#endif

#if FMI_VERSION == 2

typedef void (*Logger2)(void *, const char *, int, const char *, const char *, ...);
typedef struct {
    Logger2 logger;
    void *(*allocate_memory)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks2;
typedef struct {
    int new_discrete_states_needed, terminate, nominals_changed, values_changed, next_event_time_defined;
    double next_event_time;
} EventInfo2;

void *fmi2Instantiate(const char *name, int type, const char *guid, const char *resources, const Callbacks2 *cb, int visible,
                      int logging) {
    Model *m;
    (void)resources;
    (void)visible;
    (void)logging;
    if (type != 0 || strcmp(guid, "{spring-fmi2}") != 0) {
        cb->logger(cb->env, name, 3, "logStatusError", "wrong type or GUID %s", guid);
        return NULL;
    }
    m = (Model *)cb->allocate_memory(1, sizeof(Model));
    init(m);
    m->env = cb->env;
    m->free_memory = cb->free_memory;
    m->callbacks = cb;
    return m;
}
void fmi2FreeInstance(void *c) {
    Model *m = (Model *)c;
    m->free_memory(m);
}
int fmi2SetupExperiment(void *c, int a, double b, double d, int e, double f) {
    (void)c; (void)a; (void)b; (void)d; (void)e; (void)f;
    return 0;
}
int fmi2EnterInitializationMode(void *c) { (void)c; return 0; }
int fmi2ExitInitializationMode(void *c) { (void)c; return 0; }
int fmi2NewDiscreteStates(void *c, EventInfo2 *e) {
    (void)c;
    memset(e, 0, sizeof *e);
    return 0;
}
int fmi2EnterContinuousTimeMode(void *c) { (void)c; return 0; }
int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *value) { return set_values((Model *)c, vr, n, value); }
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *value) { return get_values((Model *)c, vr, n, value); }
int fmi2SetTime(void *c, double t) { (void)c; (void)t; return 0; }
int fmi2SetContinuousStates(void *c, const double *x, size_t n) { return set_states((Model *)c, x, n); }
int fmi2GetContinuousStates(void *c, double *x, size_t n) { return get_states((Model *)c, x, n); }
#ifndef OMIT_DERIVATIVES
int fmi2GetDerivatives(void *c, double *dx, size_t n) {
    Model *m = (Model *)c;
    int status = get_derivatives(m, dx, n);
    if (status != 0) {
        /* variadic on purpose: the importer's logger reads only the fixed arguments */
        ((const Callbacks2 *)m->callbacks)->logger(m->env, "spring", 3, "logStatusError", "u_cmd_mm out of range: %g", m->v[6]);
    }
    return status;
}
#endif

#else /* FMI 3.0 */

typedef void (*Logger3)(void *, int, const char *, const char *);

void *fmi3InstantiateModelExchange(const char *name, const char *token, const char *resources, bool visible, bool logging,
                                   void *env, Logger3 log) {
    Model *m;
    (void)name;
    (void)resources;
    (void)visible;
    (void)logging;
    if (strcmp(token, "{spring-fmi3}") != 0) {
        log(env, 3, "logStatusError", "wrong instantiation token");
        return NULL;
    }
    m = (Model *)calloc(1, sizeof(Model));
    init(m);
    m->env = env;
    m->log3 = log;
    return m;
}
void fmi3FreeInstance(void *c) { free(c); }
int fmi3EnterInitializationMode(void *c, bool a, double b, double d, bool e, double f) {
    (void)c; (void)a; (void)b; (void)d; (void)e; (void)f;
    return 0;
}
int fmi3ExitInitializationMode(void *c) { (void)c; return 0; }
int fmi3UpdateDiscreteStates(void *c, bool *a, bool *b, bool *d, bool *e, bool *f, double *g) {
    (void)c;
    *a = *b = *d = *e = *f = false;
    *g = 0.0;
    return 0;
}
int fmi3EnterContinuousTimeMode(void *c) { (void)c; return 0; }
int fmi3SetFloat64(void *c, const uint32_t *vr, size_t n, const double *value, size_t nv) {
    return nv != n ? 3 : set_values((Model *)c, vr, n, value);
}
int fmi3GetFloat64(void *c, const uint32_t *vr, size_t n, double *value, size_t nv) {
    return nv != n ? 3 : get_values((Model *)c, vr, n, value);
}
int fmi3SetTime(void *c, double t) { (void)c; (void)t; return 0; }
int fmi3SetContinuousStates(void *c, const double *x, size_t n) { return set_states((Model *)c, x, n); }
int fmi3GetContinuousStates(void *c, double *x, size_t n) { return get_states((Model *)c, x, n); }
#ifndef OMIT_DERIVATIVES
int fmi3GetContinuousStateDerivatives(void *c, double *dx, size_t n) {
    Model *m = (Model *)c;
    int status = get_derivatives(m, dx, n);
    if (status != 0) {
        m->log3(m->env, 3, "logStatusError", "u_cmd_mm out of range");
    }
    return status;
}
#endif

#endif
