/* A single-spool turbojet with a tip clearance and a thermal clearance
 * actuator, as a Model Exchange FMU: one library exporting both the FMI 2.0
 * (fmi2*) and the FMI 3.0 (fmi3*) functions, written from the standard's
 * function signatures. It is the second plant of the end-to-end tests: a
 * structurally different engine from mpcgen's built-in one (other state count,
 * names, output order, lever range and actuator), so nothing above the plant
 * interface can assume the built-in engine and still pass.
 *
 * Build: cc -std=c99 -O2 -shared -fPIC -DN_CASE=<n> turbojet.c -lm
 * (tests/support/lib.rs `turbojet_fmu` does this and writes the model
 * description for that n). N_CASE is the number of casing nodes (default 3);
 * the state count is N_CASE + 3, so -DN_CASE=97 gives the 100-state variant.
 *
 * States, in order (each also a variable, see the value references below):
 *   spool_speed_rpm            rotor speed n
 *   casing<i>_temp_k, i=1..N   casing metal nodes T_1..T_N (a chain, inner to outer)
 *   disk_temp_k                rotor disk metal temperature T_d
 *   shroud_pos_mil             thermal actuator position a
 * Inputs: pla_pct (lever, range 20..100 %), act_cmd_mil (actuator command c),
 *         load_mil (flight load L, positive closes the gap; default 0).
 * Outputs, in order: egt_k, clr_mil, n_rpm, fuel_kg_s, act_pos_mil. The independent
 * variable is time (value reference after the derivatives).
 *
 * Equations (all smooth, C-infinity in the states and inputs, no events;
 * T_a = 288.15 K ambient, n_max = 16000 rpm, n_idle = 9600 rpm):
 *   q          = (pla_pct - 20) / 80                     lever fraction
 *   n_dem      = n_idle + (n_max - n_idle) q (1 + q) / 2  governor demand (nonlinear map)
 *   r          = (n_max - n) / (n_max - n_idle)           1 at idle, 0 at max
 *   tau_n      = 0.05 + softplus(0.25 + 0.7 r) [s]        governor lag: 1 s at idle, 0.3 s at max
 *                softplus(z) = ln(1 + exp(80 z)) / 80 is z within 3e-11 for z >= 0.25: tau_n is
 *                0.3 + 0.7 r over the whole running range, and stays positive (>= 0.05 s) beyond
 *                it, so a trim's trial step far past max speed meets a sane model
 *   dn/dt      = (n_dem - n) / tau_n                      (monotone in n: tau_n + (n_dem - n) dtau_n/dn
 *                                                          = 0.3 + 0.7 (n_max - n_dem)/(n_max - n_idle) > 0
 *                                                          on the running range, so Newton finds it)
 *   s          = n / n_max
 *   g          = exp((dn/dt) / 20000 rpm/s)               acceleration fuel factor (>0)
 *   fuel_kg_s  = 0.55 s^3 g
 *   egt_k      = T_a + 620 s^2 + 100 (g - 1)
 *   T_0        = T_a + 0.8 (egt_k - T_a)                  gas temperature the casing sees
 *   dT_i/dt    = (T_{i-1} - T_i) / tau_i,  tau_i = 3 + 5 (i-1)/(N-1) s   (3..8 s; 5.5 s if N = 1)
 *   T_d*       = T_a + 300 s^2,  tau_d = 40 + 40 r^2 [s]  (80 s at idle, 40 s at max)
 *   dT_d/dt    = (T_d* - T_d) / tau_d
 *   da/dt      = (c - a) / act_tau_s
 *   clr_mil    = cold_clearance_mil
 *              + casing_growth_mil_per_k * sum_i w_i (T_i - T_a)    (casing grows: opens)
 *              - disk_growth_mil_per_k * (T_d - T_a)                (disk grows: closes)
 *              - centrifugal_growth_mil * s^2                       (blades stretch: close)
 *              - a - L                                              (actuator and load close)
 *     with w_i = 2^-(i-1) / sum_j 2^-(j-1): the inner casing nodes dominate its growth,
 *     so the clearance behaves alike for any N.
 *   n_rpm = n, act_pos_mil = a.
 * Parameters (causality parameter, fixed): cold_clearance_mil = 75,
 *   act_tau_s = 3, centrifugal_growth_mil = 25, casing_growth_mil_per_k = 0.066,
 *   disk_growth_mil_per_k = 0.042.
 *
 * Equilibrium at (pla, c): n = n_dem, T_i = T_a + 496 s^2, T_d = T_a + 300 s^2, a = c.
 * The state Jacobian is lower triangular in this order (speed drives the metals,
 * each casing node the next; the actuator is on its own), so its eigenvalues
 * are -1/tau_n, -1/tau_i, -1/tau_d and -1/act_tau_s at the equilibrium speed.
 * A snap acceleration (pla 20 -> 100, c held at 50, defaults) gives the classic
 * pinch: the blades stretch by 25 * (1 - 0.36) = 16 mil within ~1.5 s, before the
 * casing can open: from 23.25 mil at idle to 11.4 mil at 1.6 s; the casing then
 * opens it to 23.9 mil at ~23 s, and the disk closes it again to its steady
 * 20.14 mil over ~100 s (tests/e2e/fmu_plants.rs measures this, RK4 at 10 ms).
 * The start values are the equilibrium at pla 20 %, c = 50 mil.
 */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#ifndef N_CASE
#define N_CASE 3
#endif
#if N_CASE < 1 || N_CASE > 900
#error "N_CASE must be in 1..900"
#endif

/* value references: parameters, inputs, outputs, states, derivatives
 * (tests/support/lib.rs writes the model description from the same layout) */
enum {
    P_COLD_CLEARANCE,
    P_ACT_TAU,
    P_CENTRIFUGAL,
    P_CASING_GROWTH,
    P_DISK_GROWTH,
    U_PLA,
    U_CMD,
    U_LOAD,
    Y_EGT,
    Y_CLR,
    Y_N,
    Y_FUEL,
    Y_ACT,
    X_FIRST
};
#define NX (N_CASE + 3)
#define X_SPEED X_FIRST
#define X_CASING (X_FIRST + 1)
#define X_DISK (X_FIRST + 1 + N_CASE)
#define X_ACT (X_FIRST + 2 + N_CASE)
#define DX_FIRST (X_FIRST + NX)
#define N_VARS (DX_FIRST + NX)
#define VR_TIME N_VARS /* the independent variable, time [s] */

#define T_AMB_K 288.15
#define N_MAX_RPM 16000.0
#define N_IDLE_RPM 9600.0
#define PLA_MIN_PCT 20.0
#define PLA_SPAN_PCT 80.0
#define ACCEL_RATE_RPM_S 20000.0
#define FUEL_MAX_KG_S 0.55
#define EGT_RISE_K 620.0
#define EGT_ACCEL_K 100.0
#define CASING_GAS_FRACTION 0.8
#define DISK_RISE_K 300.0
#define CASING_TAU_FIRST_S 3.0
#define CASING_TAU_LAST_S 8.0

typedef struct {
    double v[N_VARS];
    double time_s;
    void *env;
    /* FMI 2 */
    void (*log2)(void *, const char *, int, const char *, const char *, ...);
    void (*free2)(void *);
    /* FMI 3 */
    void (*log3)(void *, int, const char *, const char *);
    char name[64];
} Model;

static double casing_tau_s(int i) {
    return N_CASE == 1 ? 0.5 * (CASING_TAU_FIRST_S + CASING_TAU_LAST_S)
                       : CASING_TAU_FIRST_S + (CASING_TAU_LAST_S - CASING_TAU_FIRST_S) * i / (N_CASE - 1);
}

/* ln(1 + exp(80 z)) / 80, without overflow */
static double softplus(double z) {
    double k = 80.0 * z;
    return (k > 0.0 ? k + log1p(exp(-k)) : log1p(exp(k))) / 80.0;
}

/* derivatives and outputs from the states, inputs and parameters in m->v */
static void evaluate(Model *m) {
    double *v = m->v;
    double q = (v[U_PLA] - PLA_MIN_PCT) / PLA_SPAN_PCT;
    double n = v[X_SPEED];
    double n_dem = N_IDLE_RPM + (N_MAX_RPM - N_IDLE_RPM) * q * (1.0 + q) / 2.0;
    double r = (N_MAX_RPM - n) / (N_MAX_RPM - N_IDLE_RPM);
    double n_dot = (n_dem - n) / (0.05 + softplus(0.25 + 0.7 * r));
    double s = n / N_MAX_RPM;
    double g = exp(n_dot / ACCEL_RATE_RPM_S);
    double egt = T_AMB_K + EGT_RISE_K * s * s + EGT_ACCEL_K * (g - 1.0);
    double upstream = T_AMB_K + CASING_GAS_FRACTION * (egt - T_AMB_K);
    double weight = 1.0, weights = 0.0, casing = 0.0;
    int i;
    v[DX_FIRST] = n_dot;
    for (i = 0; i < N_CASE; i++) {
        double t = v[X_CASING + i];
        v[DX_FIRST + 1 + i] = (upstream - t) / casing_tau_s(i);
        casing += weight * (t - T_AMB_K);
        weights += weight;
        weight *= 0.5;
        upstream = t;
    }
    casing /= weights;
    v[DX_FIRST + 1 + N_CASE] = (T_AMB_K + DISK_RISE_K * s * s - v[X_DISK]) / (40.0 + 40.0 * r * r);
    v[DX_FIRST + 2 + N_CASE] = (v[U_CMD] - v[X_ACT]) / v[P_ACT_TAU];
    v[Y_EGT] = egt;
    v[Y_CLR] = v[P_COLD_CLEARANCE] + v[P_CASING_GROWTH] * casing - v[P_DISK_GROWTH] * (v[X_DISK] - T_AMB_K) -
               v[P_CENTRIFUGAL] * s * s - v[X_ACT] - v[U_LOAD];
    v[Y_N] = n;
    v[Y_FUEL] = FUEL_MAX_KG_S * s * s * s * g;
    v[Y_ACT] = v[X_ACT];
}

static void init(Model *m) {
    int i;
    memset(m->v, 0, sizeof m->v);
    m->v[P_COLD_CLEARANCE] = 75.0;
    m->v[P_ACT_TAU] = 3.0;
    m->v[P_CENTRIFUGAL] = 25.0;
    m->v[P_CASING_GROWTH] = 0.066;
    m->v[P_DISK_GROWTH] = 0.042;
    m->v[U_PLA] = 20.0;
    m->v[U_CMD] = 50.0;
    /* the equilibrium at the start inputs (s = 0.6) */
    m->v[X_SPEED] = 9600.0;
    for (i = 0; i < N_CASE; i++) m->v[X_CASING + i] = 466.71;
    m->v[X_DISK] = 396.15;
    m->v[X_ACT] = 50.0;
    m->time_s = 0.0;
}

/* FMI status values (the first five agree between versions) */
enum { OK = 0, WARNING = 1, DISCARD = 2, ERROR = 3 };

static void log_error(Model *m, const char *message) {
    /* the message as the format: the messages here have no conversions */
    if (m->log2) m->log2(m->env, m->name, ERROR, "logStatusError", message);
    if (m->log3) m->log3(m->env, ERROR, "logStatusError", message);
}

/* parameters and inputs may be set; a parameter only before the model runs is
 * the standard's rule, not enforced here (the tests set them after instantiation) */
static int set_reals(Model *m, const unsigned *vr, size_t n, const double *value) {
    size_t i;
    for (i = 0; i < n; i++) {
        if (vr[i] > U_LOAD) {
            log_error(m, "only parameters and inputs can be set");
            return ERROR;
        }
        if (vr[i] == P_ACT_TAU && !(value[i] > 0.0)) {
            log_error(m, "act_tau_s must be positive");
            return ERROR;
        }
        m->v[vr[i]] = value[i];
    }
    return OK;
}
static int get_reals(Model *m, const unsigned *vr, size_t n, double *value) {
    size_t i;
    evaluate(m);
    for (i = 0; i < n; i++) {
        if (vr[i] > VR_TIME) {
            log_error(m, "unknown value reference");
            return ERROR;
        }
        value[i] = vr[i] == VR_TIME ? m->time_s : m->v[vr[i]];
    }
    return OK;
}
static int set_states(Model *m, const double *x, size_t n) {
    if (n != NX) return ERROR;
    memcpy(&m->v[X_FIRST], x, NX * sizeof *x);
    return OK;
}
static int get_states(Model *m, double *x, size_t n) {
    if (n != NX) return ERROR;
    memcpy(x, &m->v[X_FIRST], NX * sizeof *x);
    return OK;
}
static int get_derivatives(Model *m, double *dx, size_t n) {
    if (n != NX) return ERROR;
    evaluate(m);
    memcpy(dx, &m->v[DX_FIRST], NX * sizeof *dx);
    return OK;
}
static int get_nominals(double *x, size_t n) {
    size_t i;
    if (n != NX) return ERROR;
    x[0] = N_MAX_RPM;
    for (i = 1; i + 1 < n; i++) x[i] = 500.0;
    x[n - 1] = 100.0;
    return OK;
}
/* accessors of types the model has none of: fine for an empty list */
static int no_variables(Model *m, size_t n) {
    if (n == 0) return OK;
    log_error(m, "the model has no variables of this type");
    return ERROR;
}
static int unsupported(Model *m) {
    log_error(m, "not supported by this model");
    return ERROR;
}

/* ---------------------------------------------------------------- FMI 2.0 */

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate_memory)(size_t, size_t);
    void (*free_memory)(void *);
    void (*step_finished)(void *, int);
    void *env;
} Callbacks2;
typedef struct {
    int new_discrete_states_needed, terminate, nominals_changed, values_changed, next_event_time_defined;
    double next_event_time;
} EventInfo2;
#define M2 ((Model *)c)

const char *fmi2GetTypesPlatform(void) { return "default"; }
const char *fmi2GetVersion(void) { return "2.0"; }
int fmi2SetDebugLogging(void *c, int on, size_t n, const char *const *categories) {
    (void)c; (void)on; (void)n; (void)categories;
    return OK;
}
void *fmi2Instantiate(const char *name, int type, const char *guid, const char *resources, const Callbacks2 *cb, int visible,
                      int logging) {
    Model *m;
    (void)resources; (void)visible; (void)logging;
    if (type != 0 || strcmp(guid, "{turbojet-fmi2}") != 0) {
        cb->logger(cb->env, name, ERROR, "logStatusError", "Model Exchange only, and the GUID must be {turbojet-fmi2}");
        return NULL;
    }
    m = (Model *)cb->allocate_memory(1, sizeof(Model));
    if (!m) return NULL;
    init(m);
    m->env = cb->env;
    m->log2 = cb->logger;
    m->free2 = cb->free_memory;
    strncpy(m->name, name, sizeof m->name - 1);
    return m;
}
void fmi2FreeInstance(void *c) {
    if (c) M2->free2(c);
}
int fmi2SetupExperiment(void *c, int a, double b, double d, int e, double f) {
    (void)a; (void)b; (void)e; (void)f;
    M2->time_s = d;
    return OK;
}
int fmi2EnterInitializationMode(void *c) { (void)c; return OK; }
int fmi2ExitInitializationMode(void *c) { (void)c; return OK; }
int fmi2Terminate(void *c) { (void)c; return OK; }
int fmi2Reset(void *c) {
    init(M2);
    return OK;
}
int fmi2GetReal(void *c, const unsigned *vr, size_t n, double *value) { return get_reals(M2, vr, n, value); }
int fmi2SetReal(void *c, const unsigned *vr, size_t n, const double *value) { return set_reals(M2, vr, n, value); }
int fmi2GetInteger(void *c, const unsigned *vr, size_t n, int *value) { (void)vr; (void)value; return no_variables(M2, n); }
int fmi2SetInteger(void *c, const unsigned *vr, size_t n, const int *value) { (void)vr; (void)value; return no_variables(M2, n); }
int fmi2GetBoolean(void *c, const unsigned *vr, size_t n, int *value) { (void)vr; (void)value; return no_variables(M2, n); }
int fmi2SetBoolean(void *c, const unsigned *vr, size_t n, const int *value) { (void)vr; (void)value; return no_variables(M2, n); }
int fmi2GetString(void *c, const unsigned *vr, size_t n, const char **value) { (void)vr; (void)value; return no_variables(M2, n); }
int fmi2SetString(void *c, const unsigned *vr, size_t n, const char *const *value) {
    (void)vr; (void)value;
    return no_variables(M2, n);
}
int fmi2GetFMUstate(void *c, void **state) { (void)state; return unsupported(M2); }
int fmi2SetFMUstate(void *c, void *state) { (void)state; return unsupported(M2); }
int fmi2FreeFMUstate(void *c, void **state) { (void)state; return unsupported(M2); }
int fmi2SerializedFMUstateSize(void *c, void *state, size_t *size) { (void)state; (void)size; return unsupported(M2); }
int fmi2SerializeFMUstate(void *c, void *state, char *bytes, size_t size) {
    (void)state; (void)bytes; (void)size;
    return unsupported(M2);
}
int fmi2DeSerializeFMUstate(void *c, const char *bytes, size_t size, void **state) {
    (void)state; (void)bytes; (void)size;
    return unsupported(M2);
}
int fmi2GetDirectionalDerivative(void *c, const unsigned *z, size_t nz, const unsigned *v, size_t nv, const double *dv,
                                 double *dz) {
    (void)z; (void)nz; (void)v; (void)nv; (void)dv; (void)dz;
    return unsupported(M2);
}
int fmi2EnterEventMode(void *c) { (void)c; return OK; }
int fmi2NewDiscreteStates(void *c, EventInfo2 *e) {
    (void)c;
    memset(e, 0, sizeof *e);
    return OK;
}
int fmi2EnterContinuousTimeMode(void *c) { (void)c; return OK; }
int fmi2CompletedIntegratorStep(void *c, int no_set_prior, int *enter_event_mode, int *terminate) {
    (void)c; (void)no_set_prior;
    *enter_event_mode = 0;
    *terminate = 0;
    return OK;
}
int fmi2SetTime(void *c, double t) {
    M2->time_s = t;
    return OK;
}
int fmi2SetContinuousStates(void *c, const double *x, size_t n) { return set_states(M2, x, n); }
int fmi2GetDerivatives(void *c, double *dx, size_t n) { return get_derivatives(M2, dx, n); }
int fmi2GetEventIndicators(void *c, double *z, size_t n) { (void)z; return no_variables(M2, n); }
int fmi2GetContinuousStates(void *c, double *x, size_t n) { return get_states(M2, x, n); }
int fmi2GetNominalsOfContinuousStates(void *c, double *x, size_t n) { (void)c; return get_nominals(x, n); }

/* ---------------------------------------------------------------- FMI 3.0 */

typedef void (*Logger3)(void *, int, const char *, const char *);
#define M3 ((Model *)c)

const char *fmi3GetVersion(void) { return "3.0"; }
int fmi3SetDebugLogging(void *c, bool on, size_t n, const char *const *categories) {
    (void)c; (void)on; (void)n; (void)categories;
    return OK;
}
void *fmi3InstantiateModelExchange(const char *name, const char *token, const char *resources, bool visible, bool logging,
                                   void *env, Logger3 log) {
    Model *m;
    (void)resources; (void)visible; (void)logging;
    if (strcmp(token, "{turbojet-fmi3}") != 0) {
        if (log) log(env, ERROR, "logStatusError", "the instantiation token must be {turbojet-fmi3}");
        return NULL;
    }
    m = (Model *)calloc(1, sizeof(Model));
    if (!m) return NULL;
    init(m);
    m->env = env;
    m->log3 = log;
    strncpy(m->name, name, sizeof m->name - 1);
    return m;
}
void *fmi3InstantiateCoSimulation(const char *name, const char *token, const char *resources, bool visible, bool logging,
                                  bool event_mode_used, bool early_return_allowed, const uint32_t *required, size_t n,
                                  void *env, Logger3 log, void *intermediate) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)event_mode_used;
    (void)early_return_allowed; (void)required; (void)n; (void)intermediate;
    if (log) log(env, ERROR, "logStatusError", "Model Exchange only");
    return NULL;
}
void *fmi3InstantiateScheduledExecution(const char *name, const char *token, const char *resources, bool visible,
                                        bool logging, void *env, Logger3 log, void *clock_update, void *lock,
                                        void *unlock) {
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)clock_update; (void)lock;
    (void)unlock;
    if (log) log(env, ERROR, "logStatusError", "Model Exchange only");
    return NULL;
}
void fmi3FreeInstance(void *c) { free(c); }
int fmi3EnterInitializationMode(void *c, bool tolerance_defined, double tolerance, double start_s, bool stop_defined,
                                double stop_s) {
    (void)tolerance_defined; (void)tolerance; (void)stop_defined; (void)stop_s;
    M3->time_s = start_s;
    return OK;
}
int fmi3ExitInitializationMode(void *c) { (void)c; return OK; }
int fmi3EnterEventMode(void *c) { (void)c; return OK; }
int fmi3Terminate(void *c) { (void)c; return OK; }
int fmi3Reset(void *c) {
    init(M3);
    return OK;
}
int fmi3GetFloat64(void *c, const uint32_t *vr, size_t n, double *value, size_t nv) {
    if (nv != n) return unsupported(M3);
    return get_reals(M3, vr, n, value);
}
int fmi3SetFloat64(void *c, const uint32_t *vr, size_t n, const double *value, size_t nv) {
    if (nv != n) return unsupported(M3);
    return set_reals(M3, vr, n, value);
}
/* the typed accessors of types the model has none of */
#define NO_VARIABLES_OF(Type, ctype)                                                                  \
    int fmi3Get##Type(void *c, const uint32_t *vr, size_t n, ctype *value, size_t nv) {               \
        (void)vr; (void)value; (void)nv;                                                              \
        return no_variables(M3, n);                                                                   \
    }                                                                                                 \
    int fmi3Set##Type(void *c, const uint32_t *vr, size_t n, const ctype *value, size_t nv) {         \
        (void)vr; (void)value; (void)nv;                                                              \
        return no_variables(M3, n);                                                                   \
    }
NO_VARIABLES_OF(Float32, float)
NO_VARIABLES_OF(Int8, int8_t)
NO_VARIABLES_OF(UInt8, uint8_t)
NO_VARIABLES_OF(Int16, int16_t)
NO_VARIABLES_OF(UInt16, uint16_t)
NO_VARIABLES_OF(Int32, int32_t)
NO_VARIABLES_OF(UInt32, uint32_t)
NO_VARIABLES_OF(Int64, int64_t)
NO_VARIABLES_OF(UInt64, uint64_t)
NO_VARIABLES_OF(Boolean, bool)
NO_VARIABLES_OF(String, char *)
int fmi3GetBinary(void *c, const uint32_t *vr, size_t n, size_t *sizes, uint8_t **value, size_t nv) {
    (void)vr; (void)sizes; (void)value; (void)nv;
    return no_variables(M3, n);
}
int fmi3SetBinary(void *c, const uint32_t *vr, size_t n, const size_t *sizes, const uint8_t *const *value, size_t nv) {
    (void)vr; (void)sizes; (void)value; (void)nv;
    return no_variables(M3, n);
}
int fmi3GetClock(void *c, const uint32_t *vr, size_t n, bool *value) { (void)vr; (void)value; return no_variables(M3, n); }
int fmi3SetClock(void *c, const uint32_t *vr, size_t n, const bool *value) { (void)vr; (void)value; return no_variables(M3, n); }
int fmi3GetNumberOfVariableDependencies(void *c, uint32_t vr, size_t *n) { (void)vr; (void)n; return unsupported(M3); }
int fmi3GetVariableDependencies(void *c, uint32_t dependent, size_t *element, uint32_t *independent, size_t *ielement,
                                int *kind, size_t n) {
    (void)dependent; (void)element; (void)independent; (void)ielement; (void)kind; (void)n;
    return unsupported(M3);
}
int fmi3GetFMUState(void *c, void **state) { (void)state; return unsupported(M3); }
int fmi3SetFMUState(void *c, void *state) { (void)state; return unsupported(M3); }
int fmi3FreeFMUState(void *c, void **state) { (void)state; return unsupported(M3); }
int fmi3SerializedFMUStateSize(void *c, void *state, size_t *size) { (void)state; (void)size; return unsupported(M3); }
int fmi3SerializeFMUState(void *c, void *state, uint8_t *bytes, size_t size) {
    (void)state; (void)bytes; (void)size;
    return unsupported(M3);
}
int fmi3DeserializeFMUState(void *c, const uint8_t *bytes, size_t size, void **state) {
    (void)bytes; (void)size; (void)state;
    return unsupported(M3);
}
int fmi3GetDirectionalDerivative(void *c, const uint32_t *unknowns, size_t nu, const uint32_t *knowns, size_t nk,
                                 const double *seed, size_t ns, double *sensitivity, size_t nsens) {
    (void)unknowns; (void)nu; (void)knowns; (void)nk; (void)seed; (void)ns; (void)sensitivity; (void)nsens;
    return unsupported(M3);
}
int fmi3GetAdjointDerivative(void *c, const uint32_t *unknowns, size_t nu, const uint32_t *knowns, size_t nk,
                             const double *seed, size_t ns, double *sensitivity, size_t nsens) {
    (void)unknowns; (void)nu; (void)knowns; (void)nk; (void)seed; (void)ns; (void)sensitivity; (void)nsens;
    return unsupported(M3);
}
int fmi3EnterConfigurationMode(void *c) { return unsupported(M3); }
int fmi3ExitConfigurationMode(void *c) { return unsupported(M3); }
int fmi3GetIntervalDecimal(void *c, const uint32_t *vr, size_t n, double *interval, int *qualifier) {
    (void)vr; (void)interval; (void)qualifier;
    return no_variables(M3, n);
}
int fmi3GetIntervalFraction(void *c, const uint32_t *vr, size_t n, uint64_t *counter, uint64_t *resolution,
                            int *qualifier) {
    (void)vr; (void)counter; (void)resolution; (void)qualifier;
    return no_variables(M3, n);
}
int fmi3GetShiftDecimal(void *c, const uint32_t *vr, size_t n, double *shift) { (void)vr; (void)shift; return no_variables(M3, n); }
int fmi3GetShiftFraction(void *c, const uint32_t *vr, size_t n, uint64_t *counter, uint64_t *resolution) {
    (void)vr; (void)counter; (void)resolution;
    return no_variables(M3, n);
}
int fmi3SetIntervalDecimal(void *c, const uint32_t *vr, size_t n, const double *interval) {
    (void)vr; (void)interval;
    return no_variables(M3, n);
}
int fmi3SetIntervalFraction(void *c, const uint32_t *vr, size_t n, const uint64_t *counter, const uint64_t *resolution) {
    (void)vr; (void)counter; (void)resolution;
    return no_variables(M3, n);
}
int fmi3SetShiftDecimal(void *c, const uint32_t *vr, size_t n, const double *shift) { (void)vr; (void)shift; return no_variables(M3, n); }
int fmi3SetShiftFraction(void *c, const uint32_t *vr, size_t n, const uint64_t *counter, const uint64_t *resolution) {
    (void)vr; (void)counter; (void)resolution;
    return no_variables(M3, n);
}
int fmi3EvaluateDiscreteStates(void *c) { (void)c; return OK; }
int fmi3UpdateDiscreteStates(void *c, bool *needed, bool *terminate, bool *nominals_changed, bool *values_changed,
                             bool *next_time_defined, double *next_time) {
    (void)c;
    *needed = *terminate = *nominals_changed = *values_changed = *next_time_defined = false;
    *next_time = 0.0;
    return OK;
}
int fmi3EnterContinuousTimeMode(void *c) { (void)c; return OK; }
int fmi3CompletedIntegratorStep(void *c, bool no_set_prior, bool *enter_event_mode, bool *terminate) {
    (void)c; (void)no_set_prior;
    *enter_event_mode = false;
    *terminate = false;
    return OK;
}
int fmi3SetTime(void *c, double t) {
    M3->time_s = t;
    return OK;
}
int fmi3SetContinuousStates(void *c, const double *x, size_t n) { return set_states(M3, x, n); }
int fmi3GetContinuousStateDerivatives(void *c, double *dx, size_t n) { return get_derivatives(M3, dx, n); }
int fmi3GetEventIndicators(void *c, double *z, size_t n) { (void)z; return no_variables(M3, n); }
int fmi3GetContinuousStates(void *c, double *x, size_t n) { return get_states(M3, x, n); }
int fmi3GetNominalsOfContinuousStates(void *c, double *x, size_t n) { (void)c; return get_nominals(x, n); }
int fmi3GetNumberOfEventIndicators(void *c, size_t *n) {
    (void)c;
    *n = 0;
    return OK;
}
int fmi3GetNumberOfContinuousStates(void *c, size_t *n) {
    (void)c;
    *n = NX;
    return OK;
}
int fmi3EnterStepMode(void *c) { return unsupported(M3); }
int fmi3GetOutputDerivatives(void *c, const uint32_t *vr, size_t n, const int32_t *order, double *value, size_t nv) {
    (void)vr; (void)n; (void)order; (void)value; (void)nv;
    return unsupported(M3);
}
int fmi3DoStep(void *c, double t, double h, bool no_set_prior, bool *event_handling_needed, bool *terminate,
               bool *early_return, double *last_t) {
    (void)t; (void)h; (void)no_set_prior; (void)event_handling_needed; (void)terminate; (void)early_return; (void)last_t;
    return unsupported(M3);
}
int fmi3ActivateModelPartition(void *c, uint32_t clock, double t) { (void)clock; (void)t; return unsupported(M3); }
