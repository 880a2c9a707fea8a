/*
 * Dense dual active-set QP solver, square-root free (types in the header).
 *
 * Algorithm (identical, operation by operation, to the Rust module):
 *  - H = L D L' (unit lower L, D > 0).  With z_u = -H^-1 f and
 *    v = L'(z - z_u) the QP is min 1/2 v'Dv s.t. M v <= d, m_i = L^-1 g_i,
 *    d_i = w_i - g_i'z_u (m_i and u_i = H^-1 g_i computed when row i enters the
 *    working set W).
 *  - K_W = M_W D^-1 M_W' = L_K D_K L_K' is updated by bordering on an add and
 *    by deleting a row/column plus a sqrt-free rank-one update (Gill, Golub,
 *    Murray, Saunders, method C1) on a remove.
 *  - Each pass solves K_W lambda* = -d_W.  If lambda* >= -dual_tol the primal
 *    (relaxed optimum over W, z = z_u - sum_k lambda_k u_k) is formed, refined
 *    (refine_steps times: residual of the W rows in the original data, K d = r,
 *    lambda += d, z -= sum_k d_k u_k), and, among the violated rows, the one
 *    with the largest r_j^2 / (g_j'H^-1 g_j) is added, or the routine stops
 *    optimal; otherwise a partial dual step is taken and the
 *    first multiplier reaching zero is removed.
 *  - The rows come in blocks of eight (row j in block j/8). After an add, the
 *    next scan reads first the blocks where the last scan found violated rows
 *    and picks among those; only if none of their rows is violated does it read
 *    the other blocks, at the same z. The first scan of a call reads them all,
 *    so "optimal" always means that no row is violated. (Any violated row is a
 *    valid add: the dual objective still rises.)
 *  - A row whose bordered pivot is <= pivot_tol*K_jj (or |W| = nv) is linearly
 *    dependent: a dual step along the null vector (p, 1) removes a blocking row
 *    and the add is retried; no blocking row means infeasible.
 * All constants are written as casts so that {{ c.prefix }}_qp_real may be float. The sizes are
 * this controller's, compiled in, and the short loops over the variables and the working set
 * carry {{ c.prefix_upper }}_UNROLL (controller.c says where it applies).
 */

#define {{ c.prefix_upper }}_QP_ZERO (({{ c.prefix }}_qp_real)0)
#define {{ c.prefix_upper }}_QP_ONE (({{ c.prefix }}_qp_real)1)
#define {{ c.prefix_upper }}_QP_IX(i, j) (((i) * {{ c.prefix_upper }}_QP_NV_MAX) + (j))
/* The controller's QPs have exactly its size ({{ c.prefix }}_qp_solve refuses any other as INVALID_INPUT):
 * the sizes are constants, so that a compiler knows the trip count of every loop over them. */
#define {{ c.prefix_upper }}_QP_NV {{ c.prefix_upper }}_QP_NV_MAX
#define {{ c.prefix_upper }}_QP_NC {{ c.prefix_upper }}_QP_NC_MAX

static bool {{ c.prefix }}_qp_isfinite({{ c.prefix }}_qp_real x)
{
    {{ c.prefix }}_qp_real y = x - x; /* NaN for inf and NaN, 0 otherwise */
    return y == y;
}

/* x - x is 0 for a finite x and NaN for inf or NaN, so the sums below are NaN exactly when an
 * entry is not finite: no branch per entry, and four sums a compiler may pair into SIMD operations. */
static inline bool {{ c.prefix }}_qp_all_finite(const {{ c.prefix }}_qp_real *a, int n)
{
    {{ c.prefix }}_qp_real s0 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real s1 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real s2 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real s3 = {{ c.prefix_upper }}_QP_ZERO;
    int i;
    for (i = 0; (i + 3) < n; i += 4) {
        s0 += a[i] - a[i];
        s1 += a[i + 1] - a[i + 1];
        s2 += a[i + 2] - a[i + 2];
        s3 += a[i + 3] - a[i + 3];
    }
    for (; i < n; i++) {
        s0 += a[i] - a[i];
    }
    s0 += (s1 + s2) + s3;
    return s0 == s0;
}

static bool {{ c.prefix }}_qp_factor_h({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_real *h, {{ c.prefix }}_qp_real pd_tol)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    int i;
    int j;
    int k;
    {{ c.prefix }}_qp_real hmax = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real thr;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        const {{ c.prefix }}_qp_real hii = h[(i * nv) + i];
        if (hii > hmax) {
            hmax = hii;
        }
    }
    thr = pd_tol * hmax;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        {{ c.prefix }}_qp_real hii;
        {{ c.prefix }}_qp_real d;
        {{ c.prefix }}_qp_real di;
        bool ok;
        {{ c.prefix_upper }}_UNROLL
        for (j = 0; j < i; j++) {
            {{ c.prefix }}_qp_real a = h[(i * nv) + j];
            {{ c.prefix_upper }}_UNROLL
            for (k = 0; k < j; k++) {
                a -= ws->tv[k] * ws->lh[{{ c.prefix_upper }}_QP_IX(j, k)];
            }
            ws->tv[j] = a;
            ws->lh[{{ c.prefix_upper }}_QP_IX(i, j)] = a * ws->dinv[j];
        }
        hii = h[(i * nv) + i];
        d = hii;
        {{ c.prefix_upper }}_UNROLL
        for (k = 0; k < i; k++) {
            d -= ws->tv[k] * ws->lh[{{ c.prefix_upper }}_QP_IX(i, k)];
        }
        ok = (hii > {{ c.prefix_upper }}_QP_ZERO) && (d > thr);
        if (!ok) {
            return false;
        }
        di = {{ c.prefix_upper }}_QP_ONE / d;
        if (!{{ c.prefix }}_qp_isfinite(di)) {
            return false;
        }
        ws->dh[i] = d;
        ws->dinv[i] = di;
    }
    return true;
}

/* y = L^-1 g_j, g_j the column j of G' (row j of G): forward substitution with the factor of H. */
static inline void {{ c.prefix }}_qp_forward_g(const {{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p, int j, {{ c.prefix }}_qp_real *y)
{
    int i;
    int k;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < {{ c.prefix_upper }}_QP_NV; i++) {
        {{ c.prefix }}_qp_real a = p->G[(i * {{ c.prefix_upper }}_QP_NC) + j];
        {{ c.prefix_upper }}_UNROLL
        for (k = 0; k < i; k++) {
            a -= ws->lh[{{ c.prefix_upper }}_QP_IX(i, k)] * y[k];
        }
        y[i] = a;
    }
}

/* x <- L^-T x in place: back substitution with the factor of H. */
static inline void {{ c.prefix }}_qp_back_h(const {{ c.prefix }}_qp_workspace *ws, {{ c.prefix }}_qp_real *x)
{
    int i;
    int c;
    {{ c.prefix_upper }}_UNROLL
    for (i = {{ c.prefix_upper }}_QP_NV - 1; i >= 0; i--) {
        {{ c.prefix }}_qp_real a = x[i];
        {{ c.prefix_upper }}_UNROLL
        for (c = i + 1; c < {{ c.prefix_upper }}_QP_NV; c++) {
            a -= ws->lh[{{ c.prefix_upper }}_QP_IX(c, i)] * x[c];
        }
        x[i] = a;
    }
}

/* x <- L_K^-T x in place over the |W| = nw rows of the working set: back substitution with the
 * factor of K_W. */
static inline void {{ c.prefix }}_qp_back_k(const {{ c.prefix }}_qp_workspace *ws, {{ c.prefix }}_qp_real *x)
{
    const int nw = ws->nw;
    int ii;
    int c;
    {{ c.prefix_upper }}_UNROLL
    for (ii = 0; ii < {{ c.prefix_upper }}_QP_NV_MAX; ii++) {
        const int i = (nw - 1) - ii;
        if (i >= 0) {
            {{ c.prefix }}_qp_real a = x[i];
            {{ c.prefix_upper }}_UNROLL
            for (c = i + 1; c < {{ c.prefix_upper }}_QP_NV_MAX; c++) {
                if (c < nw) {
                    a -= ws->lk[{{ c.prefix_upper }}_QP_IX(c, i)] * x[c];
                }
            }
            x[i] = a;
        }
    }
}

static void {{ c.prefix }}_qp_solve_unconstrained({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_real *f)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    int i;
    int k;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        {{ c.prefix }}_qp_real a = -f[i];
        {{ c.prefix_upper }}_UNROLL
        for (k = 0; k < i; k++) {
            a -= ws->lh[{{ c.prefix_upper }}_QP_IX(i, k)] * ws->zu[k];
        }
        ws->zu[i] = a;
    }
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        ws->zu[i] = ws->zu[i] * ws->dinv[i];
    }
    {{ c.prefix }}_qp_back_h(ws, ws->zu);
}

static bool {{ c.prefix }}_qp_candidate({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p, int j, {{ c.prefix }}_qp_real pivot_tol)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    const int nw = ws->nw;
    int i;
    int k;
    int t;
    int c;
    {{ c.prefix }}_qp_real kjj = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real dnew;
    {{ c.prefix }}_qp_forward_g(ws, p, j, ws->cm);
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        ws->cs[i] = ws->cm[i] * ws->dinv[i];
    }
    {{ c.prefix_upper }}_UNROLL
    for (t = 0; (t + 1) < nv; t += 2) {
        kjj += ws->cm[t] * ws->cs[t];
        kjj += ws->cm[t + 1] * ws->cs[t + 1];
    }
    if (t < nv) {
        kjj += ws->cm[t] * ws->cs[t];
    }
    {{ c.prefix_upper }}_UNROLL
    for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
        if (k < nw) {
            {{ c.prefix }}_qp_real a = {{ c.prefix_upper }}_QP_ZERO;
            {{ c.prefix_upper }}_UNROLL
            for (t = 0; (t + 1) < nv; t += 2) {
                a += ws->m[{{ c.prefix_upper }}_QP_IX(k, t)] * ws->cs[t];
                a += ws->m[{{ c.prefix_upper }}_QP_IX(k, t + 1)] * ws->cs[t + 1];
            }
            if (t < nv) {
                a += ws->m[{{ c.prefix_upper }}_QP_IX(k, t)] * ws->cs[t];
            }
            ws->ck[k] = a;
        }
    }
    dnew = kjj;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < {{ c.prefix_upper }}_QP_NV_MAX; i++) {
        if (i < nw) {
            {{ c.prefix }}_qp_real a = ws->ck[i];
            {{ c.prefix }}_qp_real l;
            {{ c.prefix_upper }}_UNROLL
            for (c = 0; c < i; c++) {
                a -= ws->lk[{{ c.prefix_upper }}_QP_IX(i, c)] * ws->tv[c];
            }
            ws->tv[i] = a;
            l = a * ws->dkinv[i];
            ws->cl[i] = l;
            dnew -= l * a;
        }
    }
    if (nw < {{ c.prefix_upper }}_QP_NV_MAX) {
        ws->dk[nw] = dnew;
    }
    return (nw < nv) && (dnew > {{ c.prefix_upper }}_QP_ZERO) && (dnew > (pivot_tol * kjj)) &&
           {{ c.prefix }}_qp_isfinite({{ c.prefix_upper }}_QP_ONE / dnew);
}

/* d_k = w_j - g_j'z_u for row j in slot k of W (it moves with f and w; the factor does not). */
static void {{ c.prefix }}_qp_set_distance({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p, int k, int j)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    int t;
    {{ c.prefix }}_qp_real gz = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix_upper }}_UNROLL
    for (t = 0; t < nv; t++) {
        gz += p->G[(t * {{ c.prefix_upper }}_QP_NC) + j] * ws->zu[t];
    }
    ws->dw[k] = p->w[j] - gz;
}

/* The warm start is the working set the workspace already holds (same rows, same order). */
static bool {{ c.prefix }}_qp_holds(const {{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_active_set *as)
{
    bool same = as->n == ws->nw;
    int k;
    for (k = 0; same && (k < ws->nw); k++) {
        same = as->idx[k] == ws->idx[k];
    }
    return same;
}

static void {{ c.prefix }}_qp_append({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p, int j, {{ c.prefix }}_qp_real lam_j)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    const int nw = ws->nw;
    int c;
    int t;
    {{ c.prefix }}_qp_real dnew;
    if (nw >= {{ c.prefix_upper }}_QP_NV_MAX) {
        return;
    }
    {{ c.prefix_upper }}_UNROLL
    for (c = 0; c < {{ c.prefix_upper }}_QP_NV_MAX; c++) {
        if (c < nw) {
            ws->lk[{{ c.prefix_upper }}_QP_IX(nw, c)] = ws->cl[c];
        }
    }
    dnew = ws->dk[nw];
    ws->dkinv[nw] = {{ c.prefix_upper }}_QP_ONE / dnew;
    {{ c.prefix_upper }}_UNROLL
    for (t = 0; t < nv; t++) {
        ws->m[{{ c.prefix_upper }}_QP_IX(nw, t)] = ws->cm[t];
        ws->u[{{ c.prefix_upper }}_QP_IX(nw, t)] = ws->cs[t];
    }
    /* u_j = L^-T D^-1 m_j = H^-1 g_j, once per add, so that no pass back-substitutes its primal */
    {{ c.prefix }}_qp_back_h(ws, &ws->u[{{ c.prefix_upper }}_QP_IX(nw, 0)]);
    {{ c.prefix }}_qp_set_distance(ws, p, nw, j);
    ws->idx[nw] = j;
    ws->in_w[j] = true;
    ws->lam[nw] = lam_j;
    ws->nw = nw + 1;
}

static void {{ c.prefix }}_qp_remove({{ c.prefix }}_qp_workspace *ws, int r)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    /* the loops run to |W| (checked to be at most NV_MAX), not to NV_MAX with a test: a removal
     * takes place where W is small, and the tests would cost more than the work */
    const int nw = ws->nw;
    const int n = nw - 1;
    int i;
    int c;
    int t;
    int jj;
    {{ c.prefix }}_qp_real alpha;
    if ((r < 0) || (r >= nw) || (nw > {{ c.prefix_upper }}_QP_NV_MAX)) {
        return;
    }
    ws->in_w[ws->idx[r]] = false;
    for (i = r + 1; i < nw; i++) {
        ws->tv[i - r - 1] = ws->lk[{{ c.prefix_upper }}_QP_IX(i, r)];
    }
    alpha = ws->dk[r];
    for (i = r + 1; i < nw; i++) {
        for (c = 0; c < i; c++) {
            {{ c.prefix }}_qp_real v = ws->lk[{{ c.prefix_upper }}_QP_IX(i, c)];
            if (c < r) {
                ws->lk[{{ c.prefix_upper }}_QP_IX(i - 1, c)] = v;
            } else if (c > r) {
                ws->lk[{{ c.prefix_upper }}_QP_IX(i - 1, c - 1)] = v;
            } else {
                /* column r: the removed row's, dropped */
            }
        }
        ws->dk[i - 1] = ws->dk[i];
        ws->dkinv[i - 1] = ws->dkinv[i];
        ws->lam[i - 1] = ws->lam[i];
        ws->dw[i - 1] = ws->dw[i];
        {{ c.prefix_upper }}_UNROLL
        for (t = 0; t < nv; t++) {
            ws->m[{{ c.prefix_upper }}_QP_IX(i - 1, t)] = ws->m[{{ c.prefix_upper }}_QP_IX(i, t)];
            ws->u[{{ c.prefix_upper }}_QP_IX(i - 1, t)] = ws->u[{{ c.prefix_upper }}_QP_IX(i, t)];
        }
        ws->idx[i - 1] = ws->idx[i];
    }
    for (jj = r; jj < n; jj++) {
        const {{ c.prefix }}_qp_real pj = ws->tv[jj - r];
        const {{ c.prefix }}_qp_real dj = ws->dk[jj];
        const {{ c.prefix }}_qp_real dbar = dj + ((alpha * pj) * pj);
        const {{ c.prefix }}_qp_real q = {{ c.prefix_upper }}_QP_ONE / dbar;
        const {{ c.prefix }}_qp_real beta = (pj * alpha) * q;
        alpha = (dj * alpha) * q;
        ws->dk[jj] = dbar;
        ws->dkinv[jj] = q;
        for (i = jj + 1; i < n; i++) {
            const {{ c.prefix }}_qp_real tw = ws->tv[i - r] - (pj * ws->lk[{{ c.prefix_upper }}_QP_IX(i, jj)]);
            ws->tv[i - r] = tw;
            ws->lk[{{ c.prefix_upper }}_QP_IX(i, jj)] = ws->lk[{{ c.prefix_upper }}_QP_IX(i, jj)] + (beta * tw);
        }
    }
    ws->nw = n;
}

static inline void {{ c.prefix }}_qp_solve_k_in_place({{ c.prefix }}_qp_workspace *ws);

static void {{ c.prefix }}_qp_solve_lam_star({{ c.prefix }}_qp_workspace *ws)
{
    const int nw = ws->nw;
    int i;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < {{ c.prefix_upper }}_QP_NV_MAX; i++) {
        if (i < nw) {
            ws->lam_star[i] = -ws->dw[i];
        }
    }
    {{ c.prefix }}_qp_solve_k_in_place(ws);
}

/* tv = -sum_k lam_k u_k = -H^-1 G_W' lam: the primal step of the multipliers lam over W, one
 * working row at a time along its u_k (contiguous: SIMD pairs); 0 - a - b = -(a + b) exactly, so
 * each entry is the negated sum in order over W. */
static void {{ c.prefix }}_qp_direction({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_real *lam)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    const int nw = ws->nw;
    int t;
    int k;
    {{ c.prefix_upper }}_UNROLL
    for (t = 0; t < nv; t++) {
        ws->tv[t] = {{ c.prefix_upper }}_QP_ZERO;
    }
    {{ c.prefix_upper }}_UNROLL
    for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
        if (k < nw) {
            const {{ c.prefix }}_qp_real l = lam[k];
            {{ c.prefix_upper }}_UNROLL
            for (t = 0; t < nv; t++) {
                ws->tv[t] -= l * ws->u[{{ c.prefix_upper }}_QP_IX(k, t)];
            }
        }
    }
}

/* z = base + tv (base may be z itself); false if an entry is not finite (qp_all_finite's rule,
 * summed as the entries are formed). */
static bool {{ c.prefix }}_qp_step_primal({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_real *base)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    int i;
    {{ c.prefix }}_qp_real fin = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        const {{ c.prefix }}_qp_real v = base[i] + ws->tv[i];
        fin += v - v;
        ws->z[i] = v;
    }
    return fin == fin;
}

/* One step of iterative refinement: r_k = g_k'z - w_k over W, K d = r,
 * lambda <- max(lambda + d, 0), z <- z - H^-1 G_W' d (as a correction).
 * Returns false if z is not finite. */
static bool {{ c.prefix }}_qp_refine({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    int k;
    int t;
    const int nw = ws->nw;
    {{ c.prefix_upper }}_UNROLL
    for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
        if (k < nw) {
            const int j = ws->idx[k];
            {{ c.prefix }}_qp_real a = {{ c.prefix_upper }}_QP_ZERO;
            {{ c.prefix_upper }}_UNROLL
            for (t = 0; (t + 1) < nv; t += 2) {
                a += p->G[(t * {{ c.prefix_upper }}_QP_NC) + j] * ws->z[t];
                a += p->G[((t + 1) * {{ c.prefix_upper }}_QP_NC) + j] * ws->z[t + 1];
            }
            if (t < nv) {
                a += p->G[(t * {{ c.prefix_upper }}_QP_NC) + j] * ws->z[t];
            }
            ws->lam_star[k] = a - p->w[j];
        }
    }
    {{ c.prefix }}_qp_solve_k_in_place(ws);
    {{ c.prefix_upper }}_UNROLL
    for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
        if (k < nw) {
            const {{ c.prefix }}_qp_real v = ws->lam[k] + ws->lam_star[k];
            ws->lam[k] = (v > {{ c.prefix_upper }}_QP_ZERO) ? v : {{ c.prefix_upper }}_QP_ZERO;
        }
    }
    {{ c.prefix }}_qp_direction(ws, ws->lam_star);
    return {{ c.prefix }}_qp_step_primal(ws, ws->z);
}

static inline void {{ c.prefix }}_qp_solve_k_in_place({{ c.prefix }}_qp_workspace *ws)
{
    const int nw = ws->nw;
    int i;
    int c;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < {{ c.prefix_upper }}_QP_NV_MAX; i++) {
        if (i < nw) {
            {{ c.prefix }}_qp_real a = ws->lam_star[i];
            {{ c.prefix_upper }}_UNROLL
            for (c = 0; c < i; c++) {
                a -= ws->lk[{{ c.prefix_upper }}_QP_IX(i, c)] * ws->lam_star[c];
            }
            ws->lam_star[i] = a;
        }
    }
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < {{ c.prefix_upper }}_QP_NV_MAX; i++) {
        if (i < nw) {
            ws->lam_star[i] = ws->lam_star[i] * ws->dkinv[i];
        }
    }
    {{ c.prefix }}_qp_back_k(ws, ws->lam_star);
}

static bool {{ c.prefix }}_qp_compute_primal({{ c.prefix }}_qp_workspace *ws)
{
    {{ c.prefix }}_qp_direction(ws, ws->lam);
    return {{ c.prefix }}_qp_step_primal(ws, ws->zu);
}

{% if c.nc >= 8 -%}
/* r[0..8) = g_j'z - w_j for the eight rows from j0 (G by column), each sum in order over the columns
 * in a local (which a compiler may hold in registers and pair into SIMD operations); returns the
 * largest r[q] above top, or top (a NaN never counts). */
static {{ c.prefix }}_qp_real {{ c.prefix }}_qp_rows8(const {{ c.prefix }}_qp_problem *p, const {{ c.prefix }}_qp_real *z, int j0, {{ c.prefix }}_qp_real top, {{ c.prefix }}_qp_real *r)
{
    const {{ c.prefix }}_qp_real *g = &p->G[j0];
    const {{ c.prefix }}_qp_real *w = &p->w[j0];
    {{ c.prefix }}_qp_real m = top;
    int t;
    {{ c.prefix }}_qp_real a0 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a1 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a2 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a3 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a4 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a5 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a6 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix }}_qp_real a7 = {{ c.prefix_upper }}_QP_ZERO;
    {{ c.prefix_upper }}_UNROLL
    for (t = 0; t < {{ c.prefix_upper }}_QP_NV; t++) {
        const {{ c.prefix }}_qp_real zt = z[t];
        a0 += g[0] * zt;
        a1 += g[1] * zt;
        a2 += g[2] * zt;
        a3 += g[3] * zt;
        a4 += g[4] * zt;
        a5 += g[5] * zt;
        a6 += g[6] * zt;
        a7 += g[7] * zt;
        g = &g[{{ c.prefix_upper }}_QP_NC];
    }
    r[0] = a0 - w[0];
    r[1] = a1 - w[1];
    r[2] = a2 - w[2];
    r[3] = a3 - w[3];
    r[4] = a4 - w[4];
    r[5] = a5 - w[5];
    r[6] = a6 - w[6];
    r[7] = a7 - w[7];
    m = (r[0] > m) ? r[0] : m;
    m = (r[1] > m) ? r[1] : m;
    m = (r[2] > m) ? r[2] : m;
    m = (r[3] > m) ? r[3] : m;
    m = (r[4] > m) ? r[4] : m;
    m = (r[5] > m) ? r[5] : m;
    m = (r[6] > m) ? r[6] : m;
    m = (r[7] > m) ? r[7] : m;
    return m;
}
{%- endif %}

/* K_jj = g_j'H^-1 g_j = sum_i (L^-1 g_j)_i^2 D^-1_i: formed once per row while H and G stay (the
 * workspace keeps it beside the factor, problem.factor_kept). */
static {{ c.prefix }}_qp_real {{ c.prefix }}_qp_row_kjj({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p, int j)
{
    if (!ws->kjj_known[j]) {
        const int nv = {{ c.prefix_upper }}_QP_NV;
        {{ c.prefix }}_qp_real kjj = {{ c.prefix_upper }}_QP_ZERO;
        {{ c.prefix }}_qp_real y[{{ c.prefix_upper }}_QP_NV_MAX];
        int i;
        /* forward_g writes y[k] before it reads it; the zeros tell static analysis so */
        {{ c.prefix_upper }}_UNROLL
        for (i = 0; i < nv; i++) {
            y[i] = {{ c.prefix_upper }}_QP_ZERO;
        }
        {{ c.prefix }}_qp_forward_g(ws, p, j, y);
        {{ c.prefix_upper }}_UNROLL
        for (i = 0; i < nv; i++) {
            kjj += (y[i] * y[i]) * ws->dinv[i];
        }
        ws->kjj[j] = kjj;
        ws->kjj_known[j] = true;
    }
    return ws->kjj[j];
}

/* The row to add: among the rows outside W violated by more than tol (1 + |w_j|) in the blocks
 * whose bit is set in read (bit b: rows 8b .. 8b + 7; a controller has at most 256 rows, and
 * unsigned long at least 32 bits), the one with the largest r_j^2 / K_jj (the dual gain of adding
 * it alone); nc if there is none. *seen gets the bits of the blocks that hold such a row.
{%- if c.nc >= 8 %} The residuals
 * come eight rows at a time, the last eight ending at the last row: where nc is not a multiple of
 * eight they overlap the eight before (the same sums again), whose rows they skip.
{%- endif %} */
static int {{ c.prefix }}_qp_most_violated({{ c.prefix }}_qp_workspace *ws, const {{ c.prefix }}_qp_problem *p, {{ c.prefix }}_qp_real tol,
                           unsigned long read, unsigned long *seen)
{
    int best = {{ c.prefix_upper }}_QP_NC;
    {{ c.prefix }}_qp_real best_r = {{ c.prefix_upper }}_QP_ZERO;
    unsigned long found = 0UL;
    unsigned long next = 1UL; /* the bit of block j0 / 8 */
    int j0;
    for (j0 = 0; j0 < {{ c.prefix_upper }}_QP_NC; j0 += 8) {
        {{ c.prefix }}_qp_real res[8];
        const unsigned long bit = next;
        int q;
        next = next << 1;
        if ((read & bit) == 0UL) {
            continue;
        }
{%- if c.nc >= 8 %}
        const int s = ((j0 + 8) <= {{ c.prefix_upper }}_QP_NC) ? j0 : ({{ c.prefix_upper }}_QP_NC - 8);
        const int n = 8;
        /* tol (1 + |w_j|) >= tol: rows within tol of their bounds need no threshold */
        if (!({{ c.prefix }}_qp_rows8(p, ws->z, s, tol, res) > tol)) {
            continue;
        }
{%- else %}
        /* fewer than eight rows: one at a time, each sum in order over the columns */
        const int s = 0;
        const int n = {{ c.prefix_upper }}_QP_NC;
        for (q = 0; q < n; q++) {
            {{ c.prefix }}_qp_real acc = {{ c.prefix_upper }}_QP_ZERO;
            int t;
            {{ c.prefix_upper }}_UNROLL
            for (t = 0; t < {{ c.prefix_upper }}_QP_NV; t++) {
                acc += p->G[(t * {{ c.prefix_upper }}_QP_NC) + q] * ws->z[t];
            }
            res[q] = acc - p->w[q];
        }
{%- endif %}
        for (q = j0 - s; q < n; q++) {
            const int j = s + q;
            const {{ c.prefix }}_qp_real r = res[q];
            {{ c.prefix }}_qp_real wj;
            if ((!(r > tol)) || ws->in_w[j]) {
                continue;
            }
            wj = p->w[j];
            if (r > (tol * ({{ c.prefix_upper }}_QP_ONE + ((wj < {{ c.prefix_upper }}_QP_ZERO) ? -wj : wj)))) {
                const {{ c.prefix }}_qp_real kjj = {{ c.prefix }}_qp_row_kjj(ws, p, j);
                {{ c.prefix }}_qp_real sc;
                if (!(kjj > {{ c.prefix_upper }}_QP_ZERO)) {
                    return j; /* violated zero row: adding it proves infeasibility */
                }
                found |= bit;
                sc = (r * r) / kjj;
                if ((best == {{ c.prefix_upper }}_QP_NC) || (sc > best_r)) {
                    best = j;
                    best_r = sc;
                }
            }
        }
    }
    *seen = found;
    return best;
}

static {{ c.prefix }}_qp_status {{ c.prefix }}_qp_finish({{ c.prefix }}_qp_status st, int iters, const {{ c.prefix }}_qp_workspace *ws,
                           {{ c.prefix }}_qp_active_set *as, {{ c.prefix }}_qp_real *z, int *iterations)
{
    const int nv = {{ c.prefix_upper }}_QP_NV;
    const {{ c.prefix }}_qp_real *src = (st == {{ c.prefix_upper }}_QP_OPTIMAL) ? ws->z : ws->zr;
    int i;
    int k;
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        z[i] = src[i];
    }
    as->n = ws->nw;
    {{ c.prefix_upper }}_UNROLL
    for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
        const bool on = k < ws->nw;
        as->idx[k] = on ? ws->idx[k] : 0;
        as->lambda[k] = on ? ws->lam[k] : {{ c.prefix_upper }}_QP_ZERO;
    }
    *iterations = iters;
    return st;
}

static {{ c.prefix }}_qp_status {{ c.prefix }}_qp_fail({{ c.prefix }}_qp_status st, int nv, {{ c.prefix }}_qp_active_set *as, {{ c.prefix }}_qp_real *z,
                         int *iterations)
{
    if ((z != NULL) && (nv >= 1) && (nv <= {{ c.prefix_upper }}_QP_NV_MAX)) {
        int i;
        {{ c.prefix_upper }}_UNROLL
        for (i = 0; i < nv; i++) {
            z[i] = {{ c.prefix_upper }}_QP_ZERO;
        }
    }
    if (as != NULL) {
        as->n = 0;
    }
    if (iterations != NULL) {
        *iterations = 0;
    }
    return st;
}

static bool {{ c.prefix }}_qp_tol_ok({{ c.prefix }}_qp_real x)
{
    return {{ c.prefix }}_qp_isfinite(x) && (x >= {{ c.prefix_upper }}_QP_ZERO);
}

static void {{ c.prefix }}_qp_default_settings({{ c.prefix }}_qp_settings *s)
{
    if (s == NULL) {
        return;
    }
    s->max_iter = 100;
{%- if c.real == "f64" %}
    s->primal_tol = ({{ c.prefix }}_qp_real)1e-9;
    s->dual_tol = ({{ c.prefix }}_qp_real)1e-12;
    s->pivot_tol = ({{ c.prefix }}_qp_real)1e-10;
    s->pd_tol = ({{ c.prefix }}_qp_real)1e-13;
{%- else %}
    s->primal_tol = ({{ c.prefix }}_qp_real)1e-5;
    s->dual_tol = ({{ c.prefix }}_qp_real)1e-6;
    s->pivot_tol = ({{ c.prefix }}_qp_real)1e-4;
    s->pd_tol = ({{ c.prefix }}_qp_real)1e-6;
{%- endif %}
    s->refine_steps = 1;
}

static {{ c.prefix }}_qp_status {{ c.prefix }}_qp_solve(const {{ c.prefix }}_qp_problem *p, const {{ c.prefix }}_qp_settings *set,
                   {{ c.prefix }}_qp_workspace *ws, {{ c.prefix }}_qp_active_set *as, {{ c.prefix }}_qp_real *z,
                   int *iterations)
{
    int nv;
    int nc;
    int i;
    int k;
    int iters;
    int pending;
    {{ c.prefix }}_qp_real lam_pending;
    /* the bits of the blocks where the last scan of this call found violated rows (0: none yet) */
    unsigned long hot = 0UL;
    unsigned long read;
    /* x - x summed over a vector as a loop reads it: NaN exactly when an entry is not finite (the
     * rule of qp_all_finite, folded into the loops that read the multipliers anyway) */
    {{ c.prefix }}_qp_real fin;
    if ((p == NULL) || (set == NULL) || (ws == NULL) || (as == NULL) || (z == NULL) || (iterations == NULL)) {
        return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_INVALID_INPUT, (p != NULL) ? p->nv : 0, as, z, iterations);
    }
    nv = {{ c.prefix_upper }}_QP_NV;
    nc = {{ c.prefix_upper }}_QP_NC;
    if ((p->nv != nv) || (p->nc != nc)) {
        return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_INVALID_INPUT, p->nv, as, z, iterations);
    }
    if ((p->H == NULL) || (p->f == NULL) || (p->G == NULL) || (p->w == NULL) || (set->max_iter < 0) ||
        (set->refine_steps < 0) || !{{ c.prefix }}_qp_tol_ok(set->primal_tol) || !{{ c.prefix }}_qp_tol_ok(set->dual_tol) ||
        !{{ c.prefix }}_qp_tol_ok(set->pivot_tol) || !{{ c.prefix }}_qp_tol_ok(set->pd_tol)) {
        return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_INVALID_INPUT, nv, as, z, iterations);
    }
    if (!((p->matrices_finite ||
           ({{ c.prefix }}_qp_all_finite(p->H, nv * nv) && {{ c.prefix }}_qp_all_finite(p->G, nc * nv))) &&
          {{ c.prefix }}_qp_all_finite(p->f, nv) && {{ c.prefix }}_qp_all_finite(p->w, nc))) {
        return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NON_FINITE_INPUT, nv, as, z, iterations);
    }
    if (!p->h_factored && !{{ c.prefix }}_qp_factor_h(ws, p->H, set->pd_tol)) {
        return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NOT_CONVEX, nv, as, z, iterations);
    }
    {{ c.prefix }}_qp_solve_unconstrained(ws, p->f);
    if (!{{ c.prefix }}_qp_all_finite(ws->zu, nv)) {
        return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
    }
    {{ c.prefix_upper }}_UNROLL
    for (i = 0; i < nv; i++) {
        ws->zr[i] = ws->zu[i];
        ws->z[i] = ws->zu[i];
    }
    if (!(p->factor_kept && p->h_factored)) {
        for (i = 0; i < {{ c.prefix_upper }}_QP_NC_MAX; i++) {
            ws->kjj_known[i] = false;
        }
    }
    if (p->factor_kept && p->h_factored && {{ c.prefix }}_qp_holds(ws, as)) {
        /* the factor of K_W and the rows' m, s are those of this same H and G: only d_W is new */
        const int held = ws->nw;
        for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
            if (k < held) {
                {{ c.prefix }}_qp_set_distance(ws, p, k, ws->idx[k]);
                ws->lam[k] = {{ c.prefix_upper }}_QP_ZERO;
            }
        }
    } else {
        const int nwarm = (as->n < {{ c.prefix_upper }}_QP_NV_MAX) ? as->n : {{ c.prefix_upper }}_QP_NV_MAX;
        for (i = 0; i < {{ c.prefix_upper }}_QP_NC_MAX; i++) {
            ws->in_w[i] = false;
        }
        ws->nw = 0;
        for (k = 0; k < nwarm; k++) {
            const int j = as->idx[k];
            if ((j >= 0) && (j < nc) && !ws->in_w[j] && {{ c.prefix }}_qp_candidate(ws, p, j, set->pivot_tol)) {
                {{ c.prefix }}_qp_append(ws, p, j, {{ c.prefix_upper }}_QP_ZERO);
            }
        }
    }

    iters = 0;
    pending = nc;
    lam_pending = {{ c.prefix_upper }}_QP_ZERO;
    for (;;) {
        int nw;
        int r;
        {{ c.prefix }}_qp_real alpha;
        if (pending < nc) {
            if (iters >= set->max_iter) {
                return {{ c.prefix }}_qp_finish({{ c.prefix_upper }}_QP_ITERATION_LIMIT, iters, ws, as, z, iterations);
            }
            if ({{ c.prefix }}_qp_candidate(ws, p, pending, set->pivot_tol)) {
                {{ c.prefix }}_qp_append(ws, p, pending, lam_pending);
                pending = nc;
                iters += 1;
                continue;
            }
            nw = ws->nw;
            {{ c.prefix_upper }}_UNROLL
            for (i = 0; i < {{ c.prefix_upper }}_QP_NV_MAX; i++) {
                if (i < nw) {
                    ws->tv[i] = ws->cl[i];
                }
            }
            {{ c.prefix }}_qp_back_k(ws, ws->tv);
            r = nw;
            alpha = {{ c.prefix_upper }}_QP_ZERO;
            fin = {{ c.prefix_upper }}_QP_ZERO;
            {{ c.prefix_upper }}_UNROLL
            for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
                if (k < nw) {
                    const {{ c.prefix }}_qp_real x = ws->tv[k];
                    fin += x - x;
                    if (x > {{ c.prefix_upper }}_QP_ZERO) {
                        const {{ c.prefix }}_qp_real ratio = ws->lam[k] / x;
                        if ((r == nw) || (ratio < alpha)) {
                            r = k;
                            alpha = ratio;
                        }
                    }
                }
            }
            if (!(fin == fin)) {
                return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
            }
            if (r == nw) {
                return {{ c.prefix }}_qp_finish({{ c.prefix_upper }}_QP_INFEASIBLE, iters, ws, as, z, iterations);
            }
            if (!{{ c.prefix }}_qp_isfinite(alpha)) {
                return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
            }
            fin = {{ c.prefix_upper }}_QP_ZERO;
            {{ c.prefix_upper }}_UNROLL
            for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
                if (k < nw) {
                    const {{ c.prefix }}_qp_real v = ws->lam[k] - (alpha * ws->tv[k]);
                    const {{ c.prefix }}_qp_real c = ((k != r) && (v > {{ c.prefix_upper }}_QP_ZERO)) ? v : {{ c.prefix_upper }}_QP_ZERO;
                    ws->lam[k] = c;
                    fin += c - c;
                }
            }
            lam_pending += alpha;
            if (!((fin == fin) && {{ c.prefix }}_qp_isfinite(lam_pending))) {
                return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
            }
            {{ c.prefix }}_qp_remove(ws, r);
            iters += 1;
            continue;
        }

        {{ c.prefix }}_qp_solve_lam_star(ws);
        nw = ws->nw;
        r = nw;
        alpha = {{ c.prefix_upper }}_QP_ZERO;
        fin = {{ c.prefix_upper }}_QP_ZERO;
        {{ c.prefix_upper }}_UNROLL
        for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
            if (k < nw) {
                const {{ c.prefix }}_qp_real ls = ws->lam_star[k];
                fin += ls - ls;
                if (ls < -set->dual_tol) {
                    const {{ c.prefix }}_qp_real l = ws->lam[k];
                    const {{ c.prefix }}_qp_real ratio = l / (l - ls);
                    if ((r == nw) || (ratio < alpha)) {
                        r = k;
                        alpha = ratio;
                    }
                }
            }
        }
        if (!(fin == fin)) {
            return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
        }
        if (r == nw) {
            int j;
            bool rest;
            {{ c.prefix_upper }}_UNROLL
            for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
                if (k < nw) {
                    const {{ c.prefix }}_qp_real ls = ws->lam_star[k];
                    ws->lam[k] = (ls > {{ c.prefix_upper }}_QP_ZERO) ? ls : {{ c.prefix_upper }}_QP_ZERO;
                }
            }
            if (!{{ c.prefix }}_qp_compute_primal(ws)) {
                return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
            }
            for (i = 0; i < set->refine_steps; i++) {
                if (!{{ c.prefix }}_qp_refine(ws, p)) {
                    return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
                }
            }
            {{ c.prefix_upper }}_UNROLL
            for (i = 0; i < nv; i++) {
                ws->zr[i] = ws->z[i];
            }
            /* the blocks the last scan found violated first; the others only if none is now */
            rest = hot == 0UL;
            read = rest ? ~0UL : hot;
            for (;;) {
                j = {{ c.prefix }}_qp_most_violated(ws, p, set->primal_tol, read, &hot);
                if ((j < nc) || rest) {
                    break;
                }
                read = ~read;
                rest = true;
            }
            if (j >= nc) {
                return {{ c.prefix }}_qp_finish({{ c.prefix_upper }}_QP_OPTIMAL, iters, ws, as, z, iterations);
            }
            pending = j;
            lam_pending = {{ c.prefix_upper }}_QP_ZERO;
            continue;
        }
        if (iters >= set->max_iter) {
            return {{ c.prefix }}_qp_finish({{ c.prefix_upper }}_QP_ITERATION_LIMIT, iters, ws, as, z, iterations);
        }
        fin = {{ c.prefix_upper }}_QP_ZERO;
        {{ c.prefix_upper }}_UNROLL
        for (k = 0; k < {{ c.prefix_upper }}_QP_NV_MAX; k++) {
            if (k < nw) {
                const {{ c.prefix }}_qp_real l = ws->lam[k];
                const {{ c.prefix }}_qp_real v = l + (alpha * (ws->lam_star[k] - l));
                const {{ c.prefix }}_qp_real c = ((k != r) && (v > {{ c.prefix_upper }}_QP_ZERO)) ? v : {{ c.prefix_upper }}_QP_ZERO;
                ws->lam[k] = c;
                fin += c - c;
            }
        }
        if (!(fin == fin)) {
            return {{ c.prefix }}_qp_fail({{ c.prefix_upper }}_QP_NUMERICAL_ERROR, nv, as, z, iterations);
        }
        {{ c.prefix }}_qp_remove(ws, r);
        iters += 1;
    }
}
