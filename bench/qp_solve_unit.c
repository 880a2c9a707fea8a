/*
 * The emitted QP routine of one generated C module, exposed for
 * bench/qp_driver.c: this unit includes <prefix>.c (where the routine is
 * static) and wraps it in one external function, which callgrind can
 * attribute (--toggle-collect=qp_bench_solve) and the driver cannot inline.
 *
 * Build: gcc -std=c99 -O2 -DCTL_PREFIX=<prefix> -DCTL_PREFIX_UPPER=<PREFIX> -I<generated dir> -c qp_solve_unit.c
 * The module must be f64 (the dumps are f64).
 */
#define CTL_STR2(x) #x
#define CTL_STR(x) CTL_STR2(x)
#define CTL_CAT2(a, b) a##b
#define CTL_CAT(a, b) CTL_CAT2(a, b)
#define CTL(name) CTL_CAT(CTL_PREFIX, name)
#define CTLU(name) CTL_CAT(CTL_PREFIX_UPPER, name)
#include CTL_STR(CTL_PREFIX.c)

#include "qp_solve_unit.h"

/* the dumped QPs are f64: refuse to compile against an f32 module */
typedef char qp_bench_real_is_double[sizeof(CTL(_qp_real)) == sizeof(double) ? 1 : -1];

static CTL(_qp_workspace) bench_workspace;
static CTL(_qp_active_set) bench_active;

int qp_bench_nv_max(void) { return CTLU(_QP_NV_MAX); }

int qp_bench_nc_max(void) { return CTLU(_QP_NC_MAX); }

int qp_bench_solve(int nv, int nc, const double *h, const double *f, const double *g, const double *w, int max_iter,
                   int warm, int kept, double *x, int *iterations)
{
    CTL(_qp_problem) problem;
    CTL(_qp_settings) settings;
    CTL(_qp_real) z[CTLU(_QP_NV_MAX)];
    int k, status;
    problem.nv = nv;
    problem.nc = nc;
    problem.H = h;
    problem.f = f;
    /* a standalone QP: every input checked, H factored; kept (warm, H and G those of the last
     * call, which got past factoring H): as the controller with constant H and G, the checks of
     * H and G are skipped and the factors of H and of the working set are kept */
    problem.matrices_finite = kept != 0;
    problem.h_factored = kept != 0;
    problem.factor_kept = kept != 0;
    problem.G = g;
    problem.w = w;
    CTL(_qp_default_settings)(&settings);
    settings.max_iter = max_iter;
    if (!warm) {
        bench_active.n = 0;
    }
    status = (int)CTL(_qp_solve)(&problem, &settings, &bench_workspace, &bench_active, z, iterations);
    for (k = 0; k < nv; k++) {
        x[k] = (double)z[k];
    }
    return status;
}
