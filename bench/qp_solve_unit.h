/* The emitted QP routine of one generated module (see qp_solve_unit.c). */
#ifndef QP_SOLVE_UNIT_H
#define QP_SOLVE_UNIT_H

/* Largest nv and nc the module was generated for. */
int qp_bench_nv_max(void);
int qp_bench_nc_max(void);

/* min 1/2 x'Hx + f'x s.t. G x <= w (row-major H nv x nv, G nc x nv), the
 * module's default settings with max_iter; warm = 0 starts from an empty
 * working set, 1 from the previous call's. Returns the routine's status
 * (0 optimal) and writes x (nv) and the iteration count. */
int qp_bench_solve(int nv, int nc, const double *h, const double *f, const double *g, const double *w, int max_iter,
                   int warm, int kept, double *x, int *iterations);

#endif
