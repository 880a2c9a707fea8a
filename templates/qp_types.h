typedef {{ c.c_real }} {{ c.prefix }}_qp_real;

#define {{ c.prefix_upper }}_QP_NV_MAX {{ c.nv }}
#define {{ c.prefix_upper }}_QP_NC_MAX {{ c.nc }}

typedef enum {
    {{ c.prefix_upper }}_QP_OPTIMAL = 0,
    {{ c.prefix_upper }}_QP_ITERATION_LIMIT = 1,
    {{ c.prefix_upper }}_QP_INFEASIBLE = 2,
    {{ c.prefix_upper }}_QP_NOT_CONVEX = 3,
    {{ c.prefix_upper }}_QP_NON_FINITE_INPUT = 4,
    {{ c.prefix_upper }}_QP_INVALID_INPUT = 5,
    {{ c.prefix_upper }}_QP_NUMERICAL_ERROR = 6
} {{ c.prefix }}_qp_status;

typedef struct {
    int max_iter;        /* >= 0; one add or one remove = one iteration */
    {{ c.prefix }}_qp_real primal_tol;  /* row i satisfied if g_i'z - w_i <= primal_tol*(1+|w_i|) */
    {{ c.prefix }}_qp_real dual_tol;    /* lambda*_k >= -dual_tol counts as >= 0 (clamped to 0) */
    {{ c.prefix }}_qp_real pivot_tol;   /* row dependent if new pivot <= pivot_tol * K_jj */
    {{ c.prefix }}_qp_real pd_tol;      /* NOT_CONVEX if a pivot of H <= pd_tol * max H_kk */
    int refine_steps;    /* >= 0; iterative refinement steps per full dual step (default 1) */
} {{ c.prefix }}_qp_settings;

typedef struct {
    int nv; /* = {{ c.prefix_upper }}_QP_NV_MAX and nc = {{ c.prefix_upper }}_QP_NC_MAX: the routine solves this
               controller's QPs, whose sizes it compiles in (any other is INVALID_INPUT) */
    int nc;
    const {{ c.prefix }}_qp_real *H; /* nv x nv by row (only j <= i read) */
    const {{ c.prefix }}_qp_real *f;
    const {{ c.prefix }}_qp_real *G; /* nc x nv by column: G[t * nc + j] is row j, column t */
    const {{ c.prefix }}_qp_real *w;
    bool matrices_finite; /* true: the caller vouches that H and G are finite (the controller's come
                             from its constant tables), so only f and w are checked each call */
    bool h_factored;      /* true: the workspace still holds the factor of this same H from an earlier
                             call (the caller has not changed H nor used the workspace elsewhere) */
    bool factor_kept;     /* true: H and G are those of the workspace's last call (and h_factored holds):
                             a warm start equal to the working set it left keeps that set's factor */
} {{ c.prefix }}_qp_problem;

typedef struct {
{%- for f in c.active_set_fields %}
    {{ f.decl }};{% if !f.comment.is_empty() %} /* {{ f.comment }} */{% endif %}
{%- endfor %}
} {{ c.prefix }}_qp_active_set;

#define {{ c.prefix_upper }}_QP_NN ({{ c.prefix_upper }}_QP_NV_MAX * {{ c.prefix_upper }}_QP_NV_MAX)

/* Caller-owned scratch memory; contents between calls are irrelevant, except the factor of H
   (lh, dh, dinv) that a call with problem.h_factored set reuses. */
typedef struct {
{%- for f in c.workspace_fields %}
    {{ f.decl }};{% if !f.comment.is_empty() %} /* {{ f.comment }} */{% endif %}
{%- endfor %}
} {{ c.prefix }}_qp_workspace;

