//! Dense dual active-set QP solver (Goldfarb–Idnani / DAQP family), square-root free.
//!
//! Solves   minimise ½ zᵀ H z + fᵀ z   subject to   G z ≤ w   (row-wise)
//! for small dense strictly convex problems (nv ≤ NV_MAX variables, nc ≤ NC_MAX rows;
//! exactly NV_MAX and NC_MAX in an emitted controller, see `EXACT`).
//!
//! # Algorithm
//! * H = L D Lᵀ (unit lower L, diagonal D > 0, no square roots).  With
//!   z_u = −H⁻¹ f and v = Lᵀ (z − z_u) the problem becomes the least-distance problem
//!   min ½ vᵀ D v  s.t.  M v ≤ d,  with m_i = L⁻¹ g_i (row i of G, as a column) and
//!   d_i = w_i − g_iᵀ z_u.  m_i and u_i = H⁻¹ g_i are computed only when row i enters the
//!   working set W.
//! * The dual over W needs K_W = M_W D⁻¹ M_Wᵀ (= G_W H⁻¹ G_Wᵀ).  K_W = L_K D_K L_Kᵀ is kept
//!   factorised and updated by one row per add (bordering, O(|W|² + |W|·nv)) and per
//!   remove (delete row/column, then a sqrt-free rank-one LDLᵀ update of the trailing
//!   block, Gill–Golub–Murray–Saunders method C1; pivots only grow).
//! * Each pass solves K_W λ* = −d_W.  If λ* ≥ −dual_tol: λ = max(λ*, 0), the primal
//!   z = z_u − Σ_k λ_k u_k = z_u + L⁻ᵀ(−D⁻¹ M_Wᵀ λ) is the exact minimiser of the QP
//!   relaxed to the rows in W (followed by `refine_steps` (default 1) steps of iterative
//!   refinement: residual of the W rows in the original data, K_W δ = r, λ += δ,
//!   z −= Σ_k δ_k u_k as a correction); among the violated rows j ∉ W (r_j = g_jᵀ z − w_j > primal_tol·(1 + |w_j|)) the
//!   one with the largest r_j² / (g_jᵀ H⁻¹ g_j) is added (the most violated in the H⁻¹
//!   metric, sqrt-free), or the routine stops with `Optimal`.  Otherwise a partial dual step
//!   λ ← λ + α(λ* − λ) is taken until the first λ_k hits 0 and row k is removed.
//! * The scan goes by blocks of eight rows (row j in block j / 8).  After an add, the next
//!   scan reads first the blocks where the last one found violated rows and picks among
//!   those; only if none of their rows is violated does it read the other blocks, at the
//!   same z.  The first scan of a call reads every block, so `Optimal` always means that no
//!   row is violated.  (Any violated row is a valid add: the dual objective still rises.)
//! * Adding j is refused when the bordered pivot d_new ≤ pivot_tol · K_jj (or |W| = nv):
//!   g_j is then (numerically) a combination of the rows in W.  The null vector (p, 1)
//!   of the bordered K gives a dual direction that leaves the primal unchanged; the
//!   step λ_W += α p, λ_j += α is taken until the first λ_k (p_k < 0) reaches 0, row k
//!   is removed, and the addition of j is retried.  No p_k < 0 means the dual is
//!   unbounded: the rows are inconsistent, status `Infeasible`.
//! * One add or one remove is one iteration; the warm-start rows are factorised before
//!   the loop (bordering, rows that are out of range, duplicated or dependent are
//!   skipped) and are not counted.
//!
//! # What the caller gets (see [`qp_solve`])
//! * `Optimal`: z optimal, `act` = final working set (every listed row active, λ ≥ 0).
//! * `IterationLimit`, `Infeasible`: z = the last relaxed optimum (the exact minimiser
//!   subject only to the rows that were in W at the last full dual step; z_u if there
//!   was none).  It may violate rows outside that set.  `act` = working set and
//!   multipliers (dual feasible, λ ≥ 0) at the stop; valid as the next warm start.
//! * `NotConvex`, `NonFiniteInput`, `InvalidInput`, `NumericalError`: z = 0, act.n = 0.
//!
//! # Tolerances (defaults; f64 / f32)
//! primal_tol 1e-9 / 1e-5 (row i is satisfied if g_iᵀz − w_i ≤ primal_tol·(1+|w_i|)),
//! dual_tol 1e-12 / 1e-6 (λ*_k ≥ −dual_tol counts as non-negative and is clamped to 0),
//! pivot_tol 1e-10 / 1e-4 (relative pivot of the active-set factor),
//! pd_tol 1e-13 / 1e-6 (H is rejected as `NotConvex` if a pivot d_i ≤ pd_tol·max_k H_kk).
//! Rows should be scaled to comparable magnitude (O(1) entries) by the caller.
//!
//! `no_std` compatible, no allocation, no `unsafe`, no recursion, no panicking path:
//! every array access goes through `get`/`get_mut` on fixed-size arrays or slices.
//! Only the lower triangle (j ≤ i) of H is read.  `Real` is the controller's precision.

use super::Real;

/// Maximum number of variables (this controller's exact size).
pub const NV_MAX: usize = super::NV;
/// Maximum number of inequality rows (this controller's exact size).
pub const NC_MAX: usize = super::NC;
// The scan's blocks of eight rows, one bit each in a u32 (see `most_violated`).
const _: () = assert!(NC_MAX <= 256, "one u32 holds a bit for each block of eight rows");
/// Rows of a scan shorter than sixteen, its one chunk (0 from sixteen rows on, where every
/// chunk has sixteen).
const TAIL_ROWS: usize = if NC_MAX < 16 { NC_MAX } else { 0 };
/// The problems have exactly NV_MAX variables and NC_MAX rows (an emitted controller's, which
/// `qp_solve` refuses otherwise): the sizes are constants, so that the compiler knows the trip
/// count of every loop over them.  Off where one routine solves QPs of many sizes (the generator).
const EXACT: bool = super::QP_EXACT_SIZE;

const IS_F64: bool = core::mem::size_of::<Real>() == 8;
pub const DEFAULT_PRIMAL_TOL: Real = if IS_F64 { 1e-9 } else { 1e-5 };
pub const DEFAULT_DUAL_TOL: Real = if IS_F64 { 1e-12 } else { 1e-6 };
pub const DEFAULT_PIVOT_TOL: Real = if IS_F64 { 1e-10 } else { 1e-4 };
pub const DEFAULT_PD_TOL: Real = if IS_F64 { 1e-13 } else { 1e-6 };
pub const DEFAULT_MAX_ITER: u32 = 100;
pub const DEFAULT_REFINE_STEPS: u32 = 1;

/// Exit status; the numeric values are the same as the C `qp_status`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    Optimal = 0,
    IterationLimit = 1,
    Infeasible = 2,
    NotConvex = 3,
    NonFiniteInput = 4,
    InvalidInput = 5,
    NumericalError = 6,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QpOutcome {
    pub status: QpStatus,
    /// Number of adds + removes performed in the main loop.
    pub iterations: u32,
}

#[derive(Clone, Copy, Debug)]
pub struct QpSettings {
    pub max_iter: u32,
    pub primal_tol: Real,
    pub dual_tol: Real,
    pub pivot_tol: Real,
    pub pd_tol: Real,
    /// Iterative-refinement steps after each full dual step (0 = none; default 1).
    pub refine_steps: u32,
}

impl QpSettings {
    pub const fn new() -> Self {
        QpSettings {
            max_iter: DEFAULT_MAX_ITER,
            primal_tol: DEFAULT_PRIMAL_TOL,
            dual_tol: DEFAULT_DUAL_TOL,
            pivot_tol: DEFAULT_PIVOT_TOL,
            pd_tol: DEFAULT_PD_TOL,
            refine_steps: DEFAULT_REFINE_STEPS,
        }
    }
}

impl Default for QpSettings {
    fn default() -> Self {
        Self::new()
    }
}

/// Problem data.  `h`: nv×nv row-major (only j ≤ i read), `f`: nv, `g`: nc×nv by column
/// (`g[t * nc + j]` is row j, column t), `w`: nc.  Slices may be longer than needed.
#[derive(Clone, Copy, Debug)]
pub struct QpProblem<'a> {
    pub nv: usize,
    pub nc: usize,
    pub h: &'a [Real],
    pub f: &'a [Real],
    pub g: &'a [Real],
    pub w: &'a [Real],
    /// The caller vouches that `h` and `g` are finite (the controller's come from
    /// its constant tables), so only `f` and `w` are checked each call.
    pub matrices_finite: bool,
    /// The workspace still holds the factor of this same `h` from an earlier call
    /// (the caller has not changed `h` nor used the workspace elsewhere).
    pub h_factored: bool,
    /// `h` and `g` are those of the workspace's last call (and `h_factored` holds):
    /// a warm start equal to the working set it left keeps that set's factor.
    pub factor_kept: bool,
}

impl QpProblem<'_> {
    /// The variable count the loops run over (NV_MAX when `EXACT`).
    #[inline(always)]
    fn nv(&self) -> usize {
        if EXACT { NV_MAX } else { self.nv.min(NV_MAX) }
    }

    /// The row count the loops run over (NC_MAX when `EXACT`).
    #[inline(always)]
    fn nc(&self) -> usize {
        if EXACT { NC_MAX } else { self.nc }
    }
}

/// Working set, in and out.  On entry `idx[0..n]` is the warm start (n = 0: cold start;
/// out-of-range, duplicate or dependent entries are ignored); on exit it is the final
/// working set with `lambda[k]` the multiplier of row `idx[k]`.
#[derive(Clone, Copy, Debug)]
pub struct QpActiveSet {
    pub n: usize,
    pub idx: [usize; NV_MAX],
    pub lambda: [Real; NV_MAX],
}

impl QpActiveSet {
    pub const fn new() -> Self {
        QpActiveSet { n: 0, idx: [0; NV_MAX], lambda: [0.0; NV_MAX] }
    }
}

impl Default for QpActiveSet {
    fn default() -> Self {
        Self::new()
    }
}

const NN: usize = NV_MAX * NV_MAX;

/// Caller-owned scratch memory; its contents between calls are irrelevant, except the
/// factor of H (`lh`, `dh`, `dinv`) that a call with `QpProblem::h_factored` reuses.
#[derive(Clone, Debug)]
pub struct QpWorkspace {
    lh: [Real; NN],      // L of H, strict lower part, stride NV_MAX
    dh: [Real; NV_MAX],  // D of H
    dinv: [Real; NV_MAX],
    zu: [Real; NV_MAX],  // unconstrained minimiser
    m: [Real; NN],       // slot k: m_k = L⁻¹ g_k
    u: [Real; NN],       // slot k: u_k = H⁻¹ g_k = L⁻ᵀ D⁻¹ m_k
    dw: [Real; NV_MAX],  // slot k: d_k = w_k − g_kᵀ z_u
    lk: [[Real; NV_MAX]; NV_MAX], // L of K_W, strict lower part, by row
    dk: [Real; NV_MAX],  // D of K_W
    dkinv: [Real; NV_MAX],
    lam: [Real; NV_MAX],
    lam_star: [Real; NV_MAX],
    idx: [usize; NV_MAX],
    nw: usize,
    in_w: [bool; NC_MAX],
    kjj: [Real; NC_MAX],       // row j: g_jᵀH⁻¹g_j, while H and G stay
    kjj_known: [bool; NC_MAX],
    cm: [Real; NV_MAX],  // candidate m_j
    cs: [Real; NV_MAX],  // candidate D⁻¹ m_j
    ck: [Real; NV_MAX],  // candidate column of K
    cl: [Real; NV_MAX],  // candidate new row of L_K
    tv: [Real; NV_MAX],  // temporary
    z: [Real; NV_MAX],   // current primal
    zr: [Real; NV_MAX],  // last relaxed optimum
}

impl QpWorkspace {
    pub const fn new() -> Self {
        QpWorkspace {
            lh: [0.0; NN],
            dh: [0.0; NV_MAX],
            dinv: [0.0; NV_MAX],
            zu: [0.0; NV_MAX],
            m: [0.0; NN],
            u: [0.0; NN],
            dw: [0.0; NV_MAX],
            lk: [[0.0; NV_MAX]; NV_MAX],
            dk: [0.0; NV_MAX],
            dkinv: [0.0; NV_MAX],
            lam: [0.0; NV_MAX],
            lam_star: [0.0; NV_MAX],
            idx: [0; NV_MAX],
            nw: 0,
            in_w: [false; NC_MAX],
            kjj: [0.0; NC_MAX],
            kjj_known: [false; NC_MAX],
            cm: [0.0; NV_MAX],
            cs: [0.0; NV_MAX],
            ck: [0.0; NV_MAX],
            cl: [0.0; NV_MAX],
            tv: [0.0; NV_MAX],
            z: [0.0; NV_MAX],
            zr: [0.0; NV_MAX],
        }
    }
}

impl Default for QpWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

// Reads and writes out of range are no-ops (read as 0), never panics; the loops bound nv and
// |W| with `.min(NV_MAX)` (always true, checked on entry) so the compiler can drop the checks.
#[inline(always)]
fn rd(a: &[Real], i: usize) -> Real {
    match a.get(i) {
        Some(v) => *v,
        None => 0.0,
    }
}

#[inline(always)]
fn wr(a: &mut [Real], i: usize, v: Real) {
    if let Some(x) = a.get_mut(i) {
        *x = v;
    }
}

/// Entry (i, c) of the working-set factor, stored by row (0 out of range: never, the rows and
/// columns being below NV_MAX, which lets the compiler drop both checks).
#[inline(always)]
fn rd2(a: &[[Real; NV_MAX]; NV_MAX], i: usize, c: usize) -> Real {
    match a.get(i).and_then(|row| row.get(c)) {
        Some(v) => *v,
        None => 0.0,
    }
}

#[inline(always)]
fn wr2(a: &mut [[Real; NV_MAX]; NV_MAX], i: usize, c: usize, v: Real) {
    if let Some(x) = a.get_mut(i).and_then(|row| row.get_mut(c)) {
        *x = v;
    }
}

#[inline(always)]
const fn ix(i: usize, j: usize) -> usize {
    i * NV_MAX + j
}

/// x − x is 0 for a finite x and NaN for inf or NaN, so the sums are NaN
/// exactly when an entry is not finite (as the C: no branch per entry).
#[inline(always)]
fn all_finite(a: &[Real], n: usize) -> bool {
    let a = a.get(..n).unwrap_or(a);
    let mut s: [Real; 4] = [0.0; 4];
    let mut quads = a.chunks_exact(4);
    for q in &mut quads {
        for (s, x) in s.iter_mut().zip(q.iter()) {
            *s += *x - *x;
        }
    }
    let [mut s0, s1, s2, s3] = s;
    for x in quads.remainder() {
        s0 += x - x;
    }
    s0 += s1 + s2 + s3;
    s0 == s0
}

/// H = L D Lᵀ (row-oriented); false if some H_ii ≤ 0, a pivot is not > pd_tol·max_k H_kk,
/// or 1/d overflows.
fn factor_h(ws: &mut QpWorkspace, h: &[Real], nv: usize, pd_tol: Real) -> bool {
    let mut hmax: Real = 0.0;
    for i in 0..nv {
        let hii = rd(h, i * nv + i);
        if hii > hmax {
            hmax = hii;
        }
    }
    let thr = pd_tol * hmax;
    for i in 0..nv {
        for j in 0..i {
            let mut a = rd(h, i * nv + j);
            for k in 0..j {
                a -= rd(&ws.tv, k) * rd(&ws.lh, ix(j, k));
            }
            wr(&mut ws.tv, j, a);
            wr(&mut ws.lh, ix(i, j), a * rd(&ws.dinv, j));
        }
        let hii = rd(h, i * nv + i);
        let mut d = hii;
        for k in 0..i {
            d -= rd(&ws.tv, k) * rd(&ws.lh, ix(i, k));
        }
        let ok = hii > 0.0 && d > thr;
        if !ok {
            return false;
        }
        let di = 1.0 / d;
        if !di.is_finite() {
            return false;
        }
        wr(&mut ws.dh, i, d);
        wr(&mut ws.dinv, i, di);
    }
    true
}

/// y = L⁻¹ g_j, g_j the column j of Gᵀ (row j of G): forward substitution with the factor of H.
#[inline(always)]
fn forward_g(lh: &[Real; NN], p: &QpProblem<'_>, j: usize, y: &mut [Real; NV_MAX]) {
    for i in 0..p.nv() {
        let mut a = rd(p.g, i * p.nc() + j);
        for k in 0..i {
            a -= rd(lh, ix(i, k)) * rd(y, k);
        }
        wr(y, i, a);
    }
}

/// x ← L⁻ᵀ x in place over the first nv entries: back substitution with the factor of H (the
/// inner loop runs to NV_MAX with an exit, so that every index is provably in range).
#[inline(always)]
fn back_h(lh: &[Real; NN], x: &mut [Real; NV_MAX], nv: usize) {
    for ii in 0..nv {
        let i = nv - 1 - ii;
        let mut a = rd(x, i);
        for c in (i + 1)..NV_MAX {
            if c >= nv {
                break;
            }
            a -= rd(lh, ix(c, i)) * rd(x, c);
        }
        wr(x, i, a);
    }
}

/// x ← L_K⁻ᵀ x in place over the nw rows of the working set: back substitution with the factor
/// of K_W.
#[inline(always)]
fn back_k(lk: &[[Real; NV_MAX]; NV_MAX], x: &mut [Real; NV_MAX], nw: usize) {
    for ii in 0..NV_MAX {
        if ii >= nw {
            break;
        }
        let i = nw - 1 - ii;
        let mut a = rd(x, i);
        for c in (i + 1)..nw {
            a -= rd2(lk, c, i) * rd(x, c);
        }
        wr(x, i, a);
    }
}

/// z_u = −H⁻¹ f.
fn solve_unconstrained(ws: &mut QpWorkspace, f: &[Real], nv: usize) {
    for i in 0..nv {
        let mut a = -rd(f, i);
        for k in 0..i {
            a -= rd(&ws.lh, ix(i, k)) * rd(&ws.zu, k);
        }
        wr(&mut ws.zu, i, a);
    }
    for i in 0..nv {
        let a = rd(&ws.zu, i) * rd(&ws.dinv, i);
        wr(&mut ws.zu, i, a);
    }
    back_h(&ws.lh, &mut ws.zu, nv);
}

/// Border the active-set factor with row j: fills cm, cs, ck, cl and returns
/// (nonsingular, d_new).  Does not modify the factor.
fn candidate(ws: &mut QpWorkspace, p: &QpProblem<'_>, j: usize, pivot_tol: Real) -> bool {
    let nv = p.nv();
    let nw = ws.nw.min(NV_MAX);
    forward_g(&ws.lh, p, j, &mut ws.cm);
    for i in 0..nv {
        let a = rd(&ws.cm, i) * rd(&ws.dinv, i);
        wr(&mut ws.cs, i, a);
    }
    let mut kjj: Real = 0.0;
    for t in 0..nv {
        kjj += rd(&ws.cm, t) * rd(&ws.cs, t);
    }
    for k in 0..NV_MAX {
        if k >= nw {
            break;
        }
        let mut a: Real = 0.0;
        for t in 0..nv {
            a += rd(&ws.m, ix(k, t)) * rd(&ws.cs, t);
        }
        wr(&mut ws.ck, k, a);
    }
    let mut dnew = kjj;
    for i in 0..NV_MAX {
        if i >= nw {
            break;
        }
        let mut a = rd(&ws.ck, i);
        for c in 0..i {
            a -= rd2(&ws.lk, i, c) * rd(&ws.tv, c);
        }
        wr(&mut ws.tv, i, a);
        let l = a * rd(&ws.dkinv, i);
        wr(&mut ws.cl, i, l);
        dnew -= l * a;
    }
    wr(&mut ws.dk, nw, dnew); // slot nw of dk is free while |W| < NV_MAX; read by append
    nw < nv && dnew > 0.0 && dnew > pivot_tol * kjj && (1.0 / dnew).is_finite()
}

/// g_jᵀx over x's entries, row j of G (G by column: every nc-th entry from j), in order over
/// the columns; each column exactly nc long, so that the row's range check is the same for all
/// and leaves the loop.
#[inline(always)]
fn row_dot(p: &QpProblem<'_>, j: usize, x: &[Real]) -> Real {
    let mut a: Real = 0.0;
    for (col, x) in p.g.chunks_exact(p.nc().max(1)).zip(x.iter()) {
        if let Some(g) = col.get(j) {
            a += *g * *x;
        }
    }
    a
}

/// d_k = w_j − g_jᵀz_u for row j in slot k of W (it moves with f and w; the factor does not).
fn set_distance(ws: &mut QpWorkspace, p: &QpProblem<'_>, k: usize, j: usize) {
    let gz = row_dot(p, j, ws.zu.get(..p.nv()).unwrap_or(&[]));
    wr(&mut ws.dw, k, rd(p.w, j) - gz);
}

/// The warm start is the working set the workspace already holds (same rows, same order).
fn holds(ws: &QpWorkspace, act: &QpActiveSet) -> bool {
    act.n == ws.nw && act.idx.iter().zip(ws.idx.iter()).take(ws.nw).all(|(a, b)| a == b)
}

/// Append candidate row j (after a successful `candidate`) with multiplier lam_j.
fn append(ws: &mut QpWorkspace, p: &QpProblem<'_>, j: usize, lam_j: Real) {
    let nv = p.nv();
    let nw = ws.nw.min(NV_MAX);
    if nw >= NV_MAX {
        return;
    }
    for c in 0..nw {
        let v = rd(&ws.cl, c);
        wr2(&mut ws.lk, nw, c, v);
    }
    let dnew = rd(&ws.dk, nw);
    wr(&mut ws.dkinv, nw, 1.0 / dnew);
    for t in 0..nv {
        let cm = rd(&ws.cm, t);
        wr(&mut ws.m, ix(nw, t), cm);
    }
    // u_j = L⁻ᵀ D⁻¹ m_j = H⁻¹ g_j, once per add, so that no pass back-substitutes its primal
    let mut u = ws.cs;
    back_h(&ws.lh, &mut u, nv);
    for (t, v) in u.iter().enumerate().take(nv) {
        wr(&mut ws.u, ix(nw, t), *v);
    }
    set_distance(ws, p, nw, j);
    if let Some(x) = ws.idx.get_mut(nw) {
        *x = j;
    }
    if let Some(x) = ws.in_w.get_mut(j) {
        *x = true;
    }
    wr(&mut ws.lam, nw, lam_j);
    ws.nw = nw + 1;
}

/// Remove slot r from W and downdate the factor of K_W.
fn remove(ws: &mut QpWorkspace, r: usize) {
    let nw = ws.nw.min(NV_MAX);
    if r >= nw {
        return;
    }
    if let Some(&j) = ws.idx.get(r) {
        if let Some(x) = ws.in_w.get_mut(j) {
            *x = false;
        }
    }
    // column r below the diagonal, and the pivot of r
    for i in (r + 1)..nw {
        let v = rd2(&ws.lk, i, r);
        wr(&mut ws.tv, i - r - 1, v);
    }
    let mut alpha = rd(&ws.dk, r);
    // shift rows/columns of the factor and the slot data
    for i in (r + 1)..nw {
        for c in 0..i {
            let v = rd2(&ws.lk, i, c);
            if c < r {
                wr2(&mut ws.lk, i - 1, c, v);
            } else if c > r {
                wr2(&mut ws.lk, i - 1, c - 1, v);
            }
        }
        let d = rd(&ws.dk, i);
        wr(&mut ws.dk, i - 1, d);
        let d = rd(&ws.dkinv, i);
        wr(&mut ws.dkinv, i - 1, d);
        let d = rd(&ws.lam, i);
        wr(&mut ws.lam, i - 1, d);
        let d = rd(&ws.dw, i);
        wr(&mut ws.dw, i - 1, d);
        if let Some(&v) = ws.idx.get(i) {
            if let Some(x) = ws.idx.get_mut(i - 1) {
                *x = v;
            }
        }
    }
    // the slot rows of m and u after r, one place down (whole rows: entries past nv are unused)
    for a in [&mut ws.m, &mut ws.u] {
        if let Some(block) = a.get_mut(ix(r, 0)..ix(nw, 0)) {
            let mut rows = block.chunks_exact_mut(NV_MAX);
            if let Some(mut prev) = rows.next() {
                for row in rows {
                    prev.copy_from_slice(row);
                    prev = row;
                }
            }
        }
    }
    let n = nw - 1;
    // trailing block (rows/cols r..n) += alpha * t tᵀ  (method C1, alpha > 0)
    for jj in r..n {
        let pj = rd(&ws.tv, jj - r);
        let dj = rd(&ws.dk, jj);
        let dbar = dj + alpha * pj * pj;
        let q = 1.0 / dbar;
        let beta = pj * alpha * q;
        alpha = dj * alpha * q;
        wr(&mut ws.dk, jj, dbar);
        wr(&mut ws.dkinv, jj, q);
        for i in (jj + 1)..n {
            let tw = rd(&ws.tv, i - r) - pj * rd2(&ws.lk, i, jj);
            wr(&mut ws.tv, i - r, tw);
            let l = rd2(&ws.lk, i, jj) + beta * tw;
            wr2(&mut ws.lk, i, jj, l);
        }
    }
    ws.nw = n;
}

/// K_W λ* = −d_W.
fn solve_lam_star(ws: &mut QpWorkspace) {
    let nw = ws.nw.min(NV_MAX);
    for i in 0..NV_MAX {
        if i >= nw {
            break;
        }
        let v = -rd(&ws.dw, i);
        wr(&mut ws.lam_star, i, v);
    }
    solve_k_in_place(ws);
}

/// One step of iterative refinement of the full step: r_k = g_kᵀz − w_k (original data)
/// over W, K_W δ = r, λ ← max(λ + δ, 0), z ← z − H⁻¹ G_Wᵀ δ (applied as a correction so
/// that the rounding error of the large terms of z is not repeated).  False if z is not
/// finite.
fn refine(ws: &mut QpWorkspace, p: &QpProblem<'_>) -> bool {
    let nv = p.nv();
    let nw = ws.nw.min(NV_MAX);
    for k in 0..NV_MAX {
        if k >= nw {
            break;
        }
        let j = ws.idx.get(k).copied().unwrap_or(0);
        let a = row_dot(p, j, ws.z.get(..nv).unwrap_or(&[]));
        wr(&mut ws.lam_star, k, a - rd(p.w, j));
    }
    solve_k_in_place(ws);
    for k in 0..NV_MAX {
        if k >= nw {
            break;
        }
        let v = rd(&ws.lam, k) + rd(&ws.lam_star, k);
        wr(&mut ws.lam, k, if v > 0.0 { v } else { 0.0 });
    }
    direction(&mut ws.tv, &ws.u, &ws.lam_star, nv, nw);
    let base = ws.z;
    step_primal(&mut ws.z, &base, &ws.tv, nv)
}

/// lam_star ← K_W⁻¹ lam_star.
fn solve_k_in_place(ws: &mut QpWorkspace) {
    let nw = ws.nw.min(NV_MAX);
    for i in 0..NV_MAX {
        if i >= nw {
            break;
        }
        let mut a = rd(&ws.lam_star, i);
        for c in 0..i {
            a -= rd2(&ws.lk, i, c) * rd(&ws.lam_star, c);
        }
        wr(&mut ws.lam_star, i, a);
    }
    for i in 0..nw {
        let a = rd(&ws.lam_star, i) * rd(&ws.dkinv, i);
        wr(&mut ws.lam_star, i, a);
    }
    back_k(&ws.lk, &mut ws.lam_star, nw);
}

/// tv = −Σ_k λ_k u_k = −H⁻¹ G_Wᵀ λ: the primal step of the multipliers `lam` over W.
#[inline(always)]
fn direction(tv: &mut [Real; NV_MAX], u: &[Real; NN], lam: &[Real; NV_MAX], nv: usize, nw: usize) {
    for t in tv.iter_mut().take(nv) {
        *t = 0.0;
    }
    // one working row at a time along its u_k (row-major, NV_MAX a row); 0 − a − b = −(a + b)
    // exactly, so each entry is the negated sum in order over W
    for (l, uk) in lam.iter().take(nw).zip(u.chunks_exact(NV_MAX)) {
        for (t, u) in tv.iter_mut().zip(uk.iter()).take(nv) {
            *t -= *l * *u;
        }
    }
}

/// z = z_u − Σ_k λ_k u_k.  Returns false if z is not finite.
fn compute_primal(ws: &mut QpWorkspace, nv: usize) -> bool {
    let nv = nv.min(NV_MAX);
    let nw = ws.nw.min(NV_MAX);
    direction(&mut ws.tv, &ws.u, &ws.lam, nv, nw);
    step_primal(&mut ws.z, &ws.zu, &ws.tv, nv)
}

/// z = base + tv over the nv entries; false if one is not finite (`all_finite`'s rule, summed
/// as the entries are formed).
#[inline(always)]
fn step_primal(z: &mut [Real; NV_MAX], base: &[Real; NV_MAX], tv: &[Real; NV_MAX], nv: usize) -> bool {
    let mut fin: Real = 0.0;
    for ((z, b), t) in z.iter_mut().zip(base.iter()).zip(tv.iter()).take(nv) {
        let v = *b + *t;
        fin += v - v;
        *z = v;
    }
    !fin.is_nan()
}

/// r[q] = g_jᵀz − w_j for the n ≤ 16 rows j = j0 .. j0 + n − 1 (G by column), the same
/// sums as the C, each in order over the columns: sixteen or eight rows at a time in locals
/// (the C takes eight at a time, which its compilers keep in registers), the rest one by
/// one; returns the largest r[q] above tol, or tol (a NaN never counts).
fn residuals(p: &QpProblem<'_>, z: &[Real], j0: usize, n: usize, tol: Real, r: &mut [Real; 16]) -> Real {
    let zs = z.get(..p.nv()).unwrap_or(&[]);
    if EXACT && n == TAIL_ROWS && TAIL_ROWS > 0 && TAIL_ROWS < 8 {
        // the controller's one chunk, short and of constant size: all its sums in locals
        // (one by one, each of its rows would take a range check per term)
        return chunk_residuals::<TAIL_ROWS>(p, zs, j0, tol, r);
    }
    if n == 16 {
        return chunk_residuals::<16>(p, zs, j0, tol, r);
    }
    let (mut top, q0) = if n >= 8 { (chunk_residuals::<8>(p, zs, j0, tol, r), 8) } else { (tol, 0) };
    for (q, rq) in r.iter_mut().enumerate().take(n).skip(q0) {
        let mut acc: Real = 0.0;
        for t in 0..p.nv() {
            acc += rd(p.g, t * p.nc() + j0 + q) * rd(z, t);
        }
        *rq = acc - rd(p.w, j0 + q);
        top = if *rq > top { *rq } else { top };
    }
    top
}

/// r[0..N) = g_jᵀz − w_j for the N rows from j0, their sums in locals across the columns;
/// returns the largest above top. The controller's problems fill the workspace, and with the
/// constant stride the compiler knows every column's length.
#[inline(always)]
fn chunk_residuals<const N: usize>(p: &QpProblem<'_>, zs: &[Real], j0: usize, top: Real, r: &mut [Real; 16]) -> Real {
    let mut acc = [0.0; N];
    if p.nc() == NC_MAX {
        column_sums(p.g, NC_MAX.max(1), zs, j0, &mut acc);
    } else {
        column_sums(p.g, p.nc().max(1), zs, j0, &mut acc);
    }
    // each residual stored and compared as it is formed, in one pass
    let mut top = top;
    if let Some(w) = p.w.get(j0..j0 + N) {
        for ((r, acc), w) in r.iter_mut().zip(acc.iter()).zip(w.iter()) {
            let v = *acc - *w;
            *r = v;
            top = if v > top { v } else { top };
        }
    }
    top
}

/// acc[q] += Σ_t g[t·stride + j0 + q] z_t for the N rows from j0 (G by column, `stride`
/// entries a column): each column exactly `stride` long, so the rows' range check is the same
/// for every column and leaves the loop.
#[inline(always)]
fn column_sums<const N: usize>(g: &[Real], stride: usize, zs: &[Real], j0: usize, acc: &mut [Real; N]) {
    for (col, &zt) in g.chunks_exact(stride).zip(zs) {
        if let Some(g) = col.get(j0..j0 + N) {
            for (acc, g) in acc.iter_mut().zip(g.iter()) {
                *acc += *g * zt;
            }
        }
    }
}

/// K_jj = g_jᵀH⁻¹g_j = Σ_i (L⁻¹g_j)_i² D⁻¹_i: formed once per row while H and G stay
/// (the workspace keeps it beside the factor, `QpProblem::factor_kept`).
fn row_kjj(ws: &mut QpWorkspace, p: &QpProblem<'_>, j: usize) -> Real {
    if !ws.kjj_known.get(j).copied().unwrap_or(false) {
        let mut kjj: Real = 0.0;
        let mut y: [Real; NV_MAX] = [0.0; NV_MAX];
        forward_g(&ws.lh, p, j, &mut y);
        for (y, d) in y.iter().zip(ws.dinv.iter()).take(p.nv()) {
            kjj += *y * *y * *d;
        }
        wr(&mut ws.kjj, j, kjj);
        if let Some(known) = ws.kjj_known.get_mut(j) {
            *known = true;
        }
    }
    rd(&ws.kjj, j)
}

/// The row to add: among the rows outside W violated by more than tol (1 + |w_j|) in the
/// blocks whose bit is set in `read` (bit b: rows 8b .. 8b + 7; at most 256 rows), the one
/// with the largest r_j² / K_jj (the dual gain of adding it alone); nc if none. `seen` gets
/// the bits of the blocks that hold such a row.
fn most_violated(ws: &mut QpWorkspace, p: &QpProblem<'_>, tol: Real, read: u32, seen: &mut u32) -> usize {
    let mut best = p.nc();
    let mut best_r: Real = 0.0;
    let nc = p.nc().min(NC_MAX);
    let mut j0 = 0;
    // written whole by every chunk from sixteen rows on (below, the one chunk leaves the rest 0)
    let mut res = [0.0; 16];
    let mut found = 0u32;
    while j0 < nc {
        // from sixteen rows on, the last sixteen end at the last row: they overlap the sixteen
        // before (the same sums again), whose rows they skip
        let chunk = if nc >= 16 && j0 + 16 > nc { nc - 16 } else { j0 };
        let n = if nc - chunk < 16 { nc - chunk } else { 16 };
        let skip = j0 - chunk;
        // the chunk's rows from j0 are blocks b = j0 / 8 and b + 1 (row bits below skip + 8: b's)
        let b = (j0 / 8) & 31; // < 32: at most 256 rows
        let whole = chunk == j0 && n == 16;
        j0 += 16;
        let (start, len, from, rows) = match (read >> b) & 3 {
            0 => continue,
            // one block of a chunk that does not overlap: its eight rows alone
            1 if whole => (chunk, 8, 0, 0xff),
            2 if whole => (chunk + 8, 8, 0, 0xff),
            blocks => {
                let low = (1u32 << (skip + 8)) - 1;
                (chunk, n, skip, (if blocks & 1 != 0 { low } else { 0 }) | (if blocks & 2 != 0 { !low } else { 0 }))
            }
        };
        // tol (1 + |w_j|) ≥ tol: rows within tol of their bounds need no threshold
        if !(residuals(p, &ws.z, start, len, tol, &mut res) > tol) {
            continue;
        }
        // the rows of the blocks read violated by more than tol, one bit each, taken in order
        // (the entries past len that `rows` keeps stay 0, which tol ≥ 0 never counts)
        let mut over = res.iter().enumerate().skip(from).fold(0u32, |m, (q, r)| m | (u32::from(*r > tol) << q)) & rows;
        while over != 0 {
            let q = (over.trailing_zeros() as usize) & 15; // < 16: the mask has sixteen bits
            over &= over - 1;
            let (j, r) = (start + q, rd(&res, q));
            if ws.in_w.get(j).copied().unwrap_or(true) {
                continue;
            }
            let wj = rd(p.w, j);
            if r > tol * (1.0 + if wj < 0.0 { -wj } else { wj }) {
                let kjj = row_kjj(ws, p, j);
                if kjj <= 0.0 || kjj.is_nan() {
                    return j; // violated zero row: adding it proves infeasibility
                }
                found |= 1 << ((j / 8) & 31);
                let sc = r * r / kjj;
                if best == p.nc() || sc > best_r {
                    best = j;
                    best_r = sc;
                }
            }
        }
    }
    *seen = found;
    best
}

fn finish(
    st: QpStatus,
    iters: u32,
    ws: &QpWorkspace,
    nv: usize,
    act: &mut QpActiveSet,
    z: &mut [Real],
) -> QpOutcome {
    let src: &[Real] = match st {
        QpStatus::Optimal => &ws.z,
        _ => &ws.zr,
    };
    for (i, zi) in z.iter_mut().enumerate() {
        *zi = if i < nv { rd(src, i) } else { 0.0 };
    }
    act.n = ws.nw;
    for k in 0..NV_MAX {
        let on = k < ws.nw;
        if let Some(x) = act.idx.get_mut(k) {
            *x = if on { ws.idx.get(k).copied().unwrap_or(0) } else { 0 };
        }
        wr(&mut act.lambda, k, if on { rd(&ws.lam, k) } else { 0.0 });
    }
    QpOutcome { status: st, iterations: iters }
}

fn fail(st: QpStatus, act: &mut QpActiveSet, z: &mut [Real]) -> QpOutcome {
    for zi in z.iter_mut() {
        *zi = 0.0;
    }
    act.n = 0;
    QpOutcome { status: st, iterations: 0 }
}

fn settings_valid(s: &QpSettings) -> bool {
    let t = [s.primal_tol, s.dual_tol, s.pivot_tol, s.pd_tol];
    t.iter().all(|x| x.is_finite() && *x >= 0.0)
}

/// Solve the QP.  `z` must hold at least nv values (entries beyond nv are set to 0).
/// `act` is the warm start on entry and the working set on exit (see module doc).
pub fn qp_solve(
    p: &QpProblem<'_>,
    set: &QpSettings,
    ws: &mut QpWorkspace,
    act: &mut QpActiveSet,
    z: &mut [Real],
) -> QpOutcome {
    let nv = p.nv();
    let nc = p.nc();
    // p.nv, not nv: an nv beyond NV_MAX is invalid input, not a smaller problem
    let sizes_ok = (!EXACT || (p.nv == NV_MAX && p.nc == NC_MAX))
        && (1..=NV_MAX).contains(&p.nv)
        && nc <= NC_MAX
        && z.len() >= nv
        && p.h.len() >= nv * nv
        && p.f.len() >= nv
        && p.g.len() >= nc * nv
        && p.w.len() >= nc;
    if !sizes_ok || !settings_valid(set) {
        return fail(QpStatus::InvalidInput, act, z);
    }
    if !((p.matrices_finite || (all_finite(p.h, nv * nv) && all_finite(p.g, nc * nv)))
        && all_finite(p.f, nv)
        && all_finite(p.w, nc))
    {
        return fail(QpStatus::NonFiniteInput, act, z);
    }
    if !p.h_factored && !factor_h(ws, p.h, nv, set.pd_tol) {
        return fail(QpStatus::NotConvex, act, z);
    }
    solve_unconstrained(ws, p.f, nv);
    if !all_finite(&ws.zu, nv) {
        return fail(QpStatus::NumericalError, act, z);
    }
    for i in 0..nv {
        let v = rd(&ws.zu, i);
        wr(&mut ws.zr, i, v);
        wr(&mut ws.z, i, v);
    }
    if !(p.factor_kept && p.h_factored) {
        for known in ws.kjj_known.iter_mut() {
            *known = false;
        }
    }
    if p.factor_kept && p.h_factored && holds(ws, act) {
        // the factor of K_W and the rows' m, s are those of this same H and G: only d_W is new
        for k in 0..ws.nw {
            let j = ws.idx.get(k).copied().unwrap_or(0);
            set_distance(ws, p, k, j);
            wr(&mut ws.lam, k, 0.0);
        }
    } else {
        for x in ws.in_w.iter_mut() {
            *x = false;
        }
        ws.nw = 0;
        // warm start: border the factor with the given rows (not counted as iterations)
        let nwarm = if act.n < NV_MAX { act.n } else { NV_MAX };
        for k in 0..nwarm {
            let j = act.idx.get(k).copied().unwrap_or(nc);
            if j < nc && !ws.in_w.get(j).copied().unwrap_or(true) && candidate(ws, p, j, set.pivot_tol) {
                append(ws, p, j, 0.0);
            }
        }
    }

    let mut iters: u32 = 0;
    let mut pending = nc; // row waiting to be added (nc: none)
    let mut lam_pending: Real = 0.0;
    // the bits of the blocks where the last scan of this call found violated rows (0: none yet)
    let mut hot = 0u32;
    loop {
        if pending < nc {
            if iters >= set.max_iter {
                return finish(QpStatus::IterationLimit, iters, ws, nv, act, z);
            }
            if candidate(ws, p, pending, set.pivot_tol) {
                append(ws, p, pending, lam_pending);
                pending = nc;
                iters += 1;
                continue;
            }
            // dependent: null vector (p, 1), p = −L_K⁻ᵀ cl; tv holds x = −p
            let nw = ws.nw.min(NV_MAX);
            ws.tv = ws.cl;
            back_k(&ws.lk, &mut ws.tv, nw);
            let mut r = nw;
            let mut alpha: Real = 0.0;
            // `all_finite`'s rule, summed in the loops that read the values anyway
            let mut fin: Real = 0.0;
            for k in 0..nw {
                let x = rd(&ws.tv, k);
                fin += x - x;
                if x > 0.0 {
                    let ratio = rd(&ws.lam, k) / x;
                    if r == nw || ratio < alpha {
                        r = k;
                        alpha = ratio;
                    }
                }
            }
            if fin.is_nan() {
                return fail(QpStatus::NumericalError, act, z);
            }
            if r == nw {
                return finish(QpStatus::Infeasible, iters, ws, nv, act, z);
            }
            if !alpha.is_finite() {
                return fail(QpStatus::NumericalError, act, z);
            }
            let mut fin: Real = 0.0;
            for k in 0..nw {
                let v = rd(&ws.lam, k) - alpha * rd(&ws.tv, k);
                let c = if k != r && v > 0.0 { v } else { 0.0 };
                wr(&mut ws.lam, k, c);
                fin += c - c;
            }
            lam_pending += alpha;
            if fin.is_nan() || !lam_pending.is_finite() {
                return fail(QpStatus::NumericalError, act, z);
            }
            remove(ws, r);
            iters += 1;
            continue;
        }

        solve_lam_star(ws);
        let nw = ws.nw.min(NV_MAX);
        let mut r = nw;
        let mut alpha: Real = 0.0;
        let mut fin: Real = 0.0;
        for k in 0..nw {
            let ls = rd(&ws.lam_star, k);
            fin += ls - ls;
            if ls < -set.dual_tol {
                let l = rd(&ws.lam, k);
                let ratio = l / (l - ls);
                if r == nw || ratio < alpha {
                    r = k;
                    alpha = ratio;
                }
            }
        }
        if fin.is_nan() {
            return fail(QpStatus::NumericalError, act, z);
        }
        if r == nw {
            // full step: λ = max(λ*, 0), primal = relaxed optimum over W
            for k in 0..nw {
                let ls = rd(&ws.lam_star, k);
                wr(&mut ws.lam, k, if ls > 0.0 { ls } else { 0.0 });
            }
            if !compute_primal(ws, nv) {
                return fail(QpStatus::NumericalError, act, z);
            }
            for _ in 0..set.refine_steps {
                if !refine(ws, p) {
                    return fail(QpStatus::NumericalError, act, z);
                }
            }
            for i in 0..nv {
                let v = rd(&ws.z, i);
                wr(&mut ws.zr, i, v);
            }
            // the blocks the last scan found violated first; the others only if none is now
            let mut rest = hot == 0;
            let mut read = if rest { u32::MAX } else { hot };
            let j = loop {
                let j = most_violated(ws, p, set.primal_tol, read, &mut hot);
                if j < nc || rest {
                    break j;
                }
                read = !read;
                rest = true;
            };
            if j >= nc {
                return finish(QpStatus::Optimal, iters, ws, nv, act, z);
            }
            pending = j;
            lam_pending = 0.0;
            continue;
        }
        if iters >= set.max_iter {
            return finish(QpStatus::IterationLimit, iters, ws, nv, act, z);
        }
        // partial step towards λ*, drop the first multiplier that reaches zero
        let mut fin: Real = 0.0;
        for k in 0..nw {
            let l = rd(&ws.lam, k);
            let v = l + alpha * (rd(&ws.lam_star, k) - l);
            let c = if k != r && v > 0.0 { v } else { 0.0 };
            wr(&mut ws.lam, k, c);
            fin += c - c;
        }
        if fin.is_nan() {
            return fail(QpStatus::NumericalError, act, z);
        }
        remove(ws, r);
        iters += 1;
    }
}
