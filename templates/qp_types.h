typedef {{ c_real }} {{ prefix }}_qp_real;

#define {{ prefix_upper }}_QP_NV_MAX {{ nv }}
#define {{ prefix_upper }}_QP_NC_MAX {{ nc }}

typedef enum {
    {{ prefix_upper }}_QP_OPTIMAL = 0,
    {{ prefix_upper }}_QP_ITERATION_LIMIT = 1,
    {{ prefix_upper }}_QP_INFEASIBLE = 2,
    {{ prefix_upper }}_QP_NOT_CONVEX = 3,
    {{ prefix_upper }}_QP_NON_FINITE_INPUT = 4,
    {{ prefix_upper }}_QP_INVALID_INPUT = 5,
    {{ prefix_upper }}_QP_NUMERICAL_ERROR = 6
} {{ prefix }}_qp_status;

typedef struct {
    int max_iter;        /* >= 0; one add or one remove = one iteration */
    {{ prefix }}_qp_real primal_tol;  /* row i satisfied if g_i'z - w_i <= primal_tol*(1+|w_i|) */
    {{ prefix }}_qp_real dual_tol;    /* lambda*_k >= -dual_tol counts as >= 0 (clamped to 0) */
    {{ prefix }}_qp_real pivot_tol;   /* row dependent if new pivot <= pivot_tol * K_jj */
    {{ prefix }}_qp_real pd_tol;      /* NOT_CONVEX if a pivot of H <= pd_tol * max H_kk */
    int refine_steps;    /* >= 0; iterative refinement steps per full dual step (default 1) */
} {{ prefix }}_qp_settings;

typedef struct {
    int nv;
    int nc;
    const {{ prefix }}_qp_real *H;
    const {{ prefix }}_qp_real *f;
    const {{ prefix }}_qp_real *G;
    const {{ prefix }}_qp_real *w;
} {{ prefix }}_qp_problem;

typedef struct {
    int n;
    int idx[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real lambda[{{ prefix_upper }}_QP_NV_MAX];
} {{ prefix }}_qp_active_set;

#define {{ prefix_upper }}_QP_NN ({{ prefix_upper }}_QP_NV_MAX * {{ prefix_upper }}_QP_NV_MAX)

/* Caller-owned scratch memory; contents between calls are irrelevant. */
typedef struct {
    {{ prefix }}_qp_real lh[{{ prefix_upper }}_QP_NN];      /* L of H, strict lower part, stride {{ prefix_upper }}_QP_NV_MAX */
    {{ prefix }}_qp_real dh[{{ prefix_upper }}_QP_NV_MAX];  /* D of H */
    {{ prefix }}_qp_real dinv[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real zu[{{ prefix_upper }}_QP_NV_MAX];  /* unconstrained minimiser */
    {{ prefix }}_qp_real m[{{ prefix_upper }}_QP_NN];       /* slot k: m_k = L^-1 g_k */
    {{ prefix }}_qp_real s[{{ prefix_upper }}_QP_NN];       /* slot k: D^-1 m_k */
    {{ prefix }}_qp_real dw[{{ prefix_upper }}_QP_NV_MAX];  /* slot k: w_k - g_k'z_u */
    {{ prefix }}_qp_real lk[{{ prefix_upper }}_QP_NN];      /* L of K_W, strict lower part */
    {{ prefix }}_qp_real dk[{{ prefix_upper }}_QP_NV_MAX];  /* D of K_W */
    {{ prefix }}_qp_real dkinv[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real lam[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real lam_star[{{ prefix_upper }}_QP_NV_MAX];
    int idx[{{ prefix_upper }}_QP_NV_MAX];
    int nw;
    unsigned char in_w[{{ prefix_upper }}_QP_NC_MAX];
    {{ prefix }}_qp_real cm[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real cs[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real ck[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real cl[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real tv[{{ prefix_upper }}_QP_NV_MAX];
    {{ prefix }}_qp_real z[{{ prefix_upper }}_QP_NV_MAX];   /* current primal */
    {{ prefix }}_qp_real zr[{{ prefix_upper }}_QP_NV_MAX];  /* last relaxed optimum */
} {{ prefix }}_qp_workspace;

