//! Tables → askama contexts → files. The emitters see only the
//! `ControllerTables` (plus the code-generation options of the config);
//! the Rust and the C templates print the same arrays, so they cannot
//! drift apart. Everything that depends only on the grid point is a table;
//! what depends only on the config is a constant.

use crate::config::{Config, Language, ModelKind, Precision, PredictionMode};
use crate::engine::modelled::{CLR, UACT, XN2};
use crate::tables::ControllerTables;
use askama::Template;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// One static table: `outer` grid points (1 for a config constant) of `inner` values each.
pub struct Table {
    /// Upper-case name (`MODEL_A`); C prefixes it.
    pub name: String,
    /// What it holds, its shape and layout.
    pub doc: String,
    pub outer: usize,
    pub inner: usize,
    /// Printed literals, one string of comma-separated values per grid point.
    pub rows: Vec<String>,
    /// A matrix stored by its pattern (the entries that are nonzero at some
    /// grid point, row by row); `inner` is then the number of stored entries.
    pub pattern: Option<Pattern>,
}

/// Where the stored entries of a matrix table sit.
pub struct Pattern {
    /// Matrix rows + 1: row r holds stored entries `row_start[r] .. row_start[r + 1]`.
    pub row_starts: usize,
    /// Printed `row_start` list.
    pub row_start: String,
    /// Printed column of each stored entry.
    pub col: String,
}

impl Table {
    /// Bytes of the table in a precision: its values plus, for a pattern, the u16 indices.
    pub fn bytes(&self, real: usize) -> usize {
        self.outer * self.inner * real + self.pattern.as_ref().map_or(0, |p| 2 * (p.row_starts + self.inner))
    }
}

/// One scalar constant.
pub struct Constant {
    pub name: String,
    pub doc: String,
    /// Printed literal.
    pub value: String,
}

/// Everything the templates print.
pub struct Context {
    pub version: String,
    pub config_hash: String,
    pub prefix: String,
    pub prefix_upper: String,
    /// `f64` / `f32`.
    pub real: String,
    /// `double` / `float`.
    pub c_real: String,
    pub model_kind: String,
    pub prediction: String,
    pub rate_based: bool,
    pub scheduled: bool,
    pub has_rate_limit: bool,
    pub nz: usize,
    pub n: usize,
    pub ny: usize,
    pub ng: usize,
    pub p: usize,
    pub m: usize,
    pub nq: usize,
    pub nzv: usize,
    pub nv: usize,
    pub nc: usize,
    pub n_clr_rows: usize,
    /// Stages whose command the stroke rows bound (`mpc_qp::command_stages`).
    pub n_stroke: usize,
    pub idx_xn2: usize,
    pub idx_clr: usize,
    pub idx_uact: usize,
    pub max_iterations: usize,
    /// Input-fault policy counts: stale run lengths (NY, comma-separated) and
    /// the bad samples before safe mode.
    pub fault_stale_samples: String,
    pub fault_safe_after_samples: u32,
    pub constants: Vec<Constant>,
    pub tables: Vec<Table>,
    pub state_names: Vec<String>,
}

#[derive(Template)]
#[template(path = "controller.rs", escape = "none")]
struct RustModule<'a> {
    c: &'a Context,
}

#[derive(Template)]
#[template(path = "controller.h", escape = "none")]
struct CHeader<'a> {
    c: &'a Context,
}

#[derive(Template)]
#[template(path = "controller.c", escape = "none")]
struct CSource<'a> {
    c: &'a Context,
}

/// Data sizes of one precision.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct DataBytes {
    /// Bytes of static tables (flash).
    pub table_bytes: usize,
    /// Bytes of the caller-owned C state struct (RAM; `sizeof`, natural alignment).
    pub state_bytes: usize,
}

/// Sizes reported in the manifest: the configured precision and both
/// precisions, so RAM and flash data can be read without building.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Footprint {
    /// Bytes of static tables in the configured precision.
    pub table_bytes: usize,
    /// Bytes of the C state struct in the configured precision.
    pub state_bytes: usize,
    pub f32: DataBytes,
    pub f64: DataBytes,
}

/// The emitted files.
pub struct Emitted {
    /// (file name, contents) in a fixed order.
    pub files: Vec<(String, String)>,
    pub footprint: Footprint,
    pub context_summary: serde_json::Value,
}

fn literal(v: f64, precision: Precision, c: bool) -> String {
    match precision {
        Precision::F64 => format!("{v:?}"),
        Precision::F32 => {
            let s = format!("{:?}", v as f32);
            if c { format!("{s}f") } else { s }
        }
    }
}

fn flat_rows(m: &DMatrix<f64>) -> Vec<f64> {
    (0..m.nrows()).flat_map(|i| (0..m.ncols()).map(move |j| (i, j))).map(|(i, j)| m[(i, j)]).collect()
}

struct Builder {
    precision: Precision,
    c: bool,
    tables: Vec<Table>,
}

impl Builder {
    fn table(&mut self, name: &str, doc: &str, per_point: Vec<Vec<f64>>) {
        let inner = per_point.first().map_or(0, |v| v.len());
        let rows = per_point
            .iter()
            .map(|v| v.iter().map(|x| literal(*x, self.precision, self.c)).collect::<Vec<_>>().join(", "))
            .collect();
        self.tables.push(Table {
            name: name.into(),
            doc: doc.into(),
            outer: per_point.len(),
            inner,
            rows,
            pattern: None,
        });
    }

    /// A matrix per grid point stored by its pattern: entries that are zero at
    /// every grid point are not stored (the R-LPV output matrix is a selector,
    /// A and Ψ have zero blocks), so they cost neither flash nor a multiply.
    /// Skipping an exact zero leaves every sum bit for bit as the dense one.
    fn matrix_table(&mut self, name: &str, doc: &str, per_point: Vec<&DMatrix<f64>>) {
        let Some(first) = per_point.first() else { return };
        let (rows, cols) = first.shape();
        let mut entries: Vec<(usize, usize)> = (0..rows)
            .flat_map(|i| (0..cols).map(move |j| (i, j)))
            .filter(|&(i, j)| per_point.iter().any(|m| m[(i, j)] != 0.0))
            .collect();
        if entries.is_empty() {
            // C has no empty arrays: keep one (zero) entry
            entries.push((0, 0));
        }
        let index =
            |k: usize| u16::try_from(k).expect("p <= 200 and the model size bound every table below 65 536 entries");
        let row_start: Vec<u16> =
            (0..=rows).map(|r| index(entries.iter().take_while(|&&(i, _)| i < r).count())).collect();
        let values = per_point.iter().map(|m| entries.iter().map(|&(i, j)| m[(i, j)]).collect()).collect();
        self.table(name, doc, values);
        if let Some(t) = self.tables.last_mut() {
            t.pattern = Some(Pattern {
                row_starts: rows + 1,
                row_start: row_start.iter().map(|k| k.to_string()).collect::<Vec<_>>().join(", "),
                col: entries.iter().map(|&(_, j)| index(j).to_string()).collect::<Vec<_>>().join(", "),
            });
        }
    }
}

/// A stable 64-bit FNV-1a hash of the config text as TOML (every field
/// spelled out), printed in hex: the same design gives the same hash.
pub fn config_hash(config: &Config) -> String {
    crate::output::fnv1a64(&config.to_toml())
}

/// Build the template context for one language.
pub fn context(config: &Config, t: &ControllerTables, c_language: bool) -> Context {
    let precision = config.codegen.precision;
    let lit = |v: f64| literal(v, precision, c_language);
    let mut b = Builder { precision, c: c_language, tables: vec![] };
    let (nz, n, ny, ng, p, m) = (t.nz, t.n, t.ny, t.points.len(), t.p, t.m);
    let nzv = nz + 1;
    let nq = p;
    let pts = &t.points;
    b.table(
        "GRID_RHO_RPM",
        "Scheduling grid: equilibrium fan speed XN2 [rpm] of each linearisation point, increasing.",
        vec![t.grid_rho_rpm.clone()],
    );
    b.matrix_table(
        "MODEL_A",
        "Discrete state matrix A (NZ x NZ, by pattern) per grid point: z+ = A z + B_u u + B_v v + e.",
        pts.iter().map(|g| &g.discrete.a).collect(),
    );
    b.table(
        "MODEL_BU",
        "Input column B_u (NZ) per grid point (u = command rate u' [mil/s] for R-LPV, command [mil] for Jacobian).",
        pts.iter().map(|g| g.discrete.b_u.column(0).iter().copied().collect()).collect(),
    );
    b.table(
        "MODEL_BV",
        "Measured-disturbance column B_v (NZ) per grid point (v = PLA rate [%/s] for R-LPV, PLA [%] for Jacobian).",
        pts.iter().map(|g| g.discrete.b_v.column(0).iter().copied().collect()).collect(),
    );
    b.table(
        "MODEL_E",
        "Affine state term e (NZ) per grid point (zero for R-LPV).",
        pts.iter().map(|g| g.discrete.e.iter().copied().collect()).collect(),
    );
    b.matrix_table(
        "MODEL_C",
        "Output matrix C (NY x NZ, by pattern) per grid point: y = C z + D_u u + D_v v + f.",
        pts.iter().map(|g| &g.discrete.c).collect(),
    );
    b.table(
        "MODEL_DU",
        "Output feed-through of the last applied input D_u (NY) per grid point.",
        pts.iter().map(|g| g.discrete.d_u.column(0).iter().copied().collect()).collect(),
    );
    b.table(
        "MODEL_DV",
        "Output feed-through of the measured disturbance D_v (NY) per grid point.",
        pts.iter().map(|g| g.discrete.d_v.column(0).iter().copied().collect()).collect(),
    );
    b.table(
        "MODEL_F",
        "Affine output term f (NY) per grid point (zero for R-LPV).",
        pts.iter().map(|g| g.discrete.f.iter().copied().collect()).collect(),
    );
    b.matrix_table(
        "KALMAN_M",
        "Steady-state Kalman measurement-update gain M (NZ x NY, by pattern) per grid point.",
        pts.iter().map(|g| &g.kalman.gain).collect(),
    );
    if t.model_kind == ModelKind::Jacobian {
        b.table(
            "REST_X0",
            "Jacobian LPV: equilibrium state x0 (N) per grid point.",
            pts.iter().map(|g| g.linear.x0.iter().copied().collect()).collect(),
        );
        b.table(
            "REST_SU",
            "Jacobian LPV: rest-state sensitivity to the command -A^-1 B1 (N) per grid point.",
            pts.iter().map(|g| g.rest_per_uact.iter().copied().collect()).collect(),
        );
        b.table(
            "REST_SV",
            "Jacobian LPV: rest-state sensitivity to PLA -A^-1 B2 (N) per grid point.",
            pts.iter().map(|g| g.rest_per_pla.iter().copied().collect()).collect(),
        );
        b.table(
            "REST_UV0",
            "Jacobian LPV: equilibrium command u0 [mil] and PLA v0 [%] per grid point.",
            pts.iter().map(|g| vec![g.linear.u0, g.pla_pct]).collect(),
        );
    }
    let scheduled = t.prediction == PredictionMode::Scheduled;
    if scheduled {
        // config-only QP terms: 2R on the moves plus the R-LPV command-step cost
        let r = crate::tables::move_weights(t.model_kind, m, t.r_move);
        let mut qp = crate::predict::QpMaps {
            hessian: DMatrix::from_diagonal(&(&r * 2.0)),
            grad_z: DMatrix::zeros(m, nzv),
            grad_s: DMatrix::zeros(m, 1),
            grad_k: DVector::zeros(m),
            grad_ref: DMatrix::zeros(m, 1),
        };
        crate::tables::add_command_move_cost(t.model_kind, &mut qp, p, m, t.sample_time_s, t.r_move);
        b.table(
            "MOVE_COST_H",
            "Move cost added to the Hessian, 2R plus the R-LPV command-step cost (M x M, row-major).",
            vec![flat_rows(&qp.hessian)],
        );
        b.table(
            "MOVE_COST_F",
            "Move cost gradient per unit last rate u'_{k-1} (M; zero for Jacobian).",
            vec![qp.grad_z.column(nzv - 1).iter().copied().collect()],
        );
    } else {
        b.matrix_table(
            "PSI",
            "Frozen prediction: free response to z = [estimate; last input] (NQ x NZV, rows CLR_1 .. CLR_P, by pattern) per grid point.",
            pts.iter().map(|g| &g.frozen.psi).collect(),
        );
        b.table(
            "THETA",
            "Frozen prediction: response to the moves (NQ x M, row-major) per grid point.",
            pts.iter().map(|g| flat_rows(&g.frozen.theta)).collect(),
        );
        b.table(
            "PHI",
            "Frozen prediction: response to the held measured disturbance (NQ) per grid point.",
            pts.iter().map(|g| g.frozen.phi.column(0).iter().copied().collect()).collect(),
        );
        b.table(
            "KVEC",
            "Frozen prediction: response to the affine terms (NQ) per grid point.",
            pts.iter().map(|g| g.frozen.k.iter().copied().collect()).collect(),
        );
        b.table(
            "HESS",
            "QP Hessian over the moves 2(Theta' Q Theta + R) plus the command-step cost (M x M) per grid point.",
            pts.iter().map(|g| flat_rows(&g.frozen.hessian)).collect(),
        );
        b.matrix_table(
            "GRAD_Z",
            "QP gradient map of z (M x NZV, by pattern) per grid point.",
            pts.iter().map(|g| &g.frozen.grad_z).collect(),
        );
        b.table(
            "GRAD_S",
            "QP gradient map of the measured disturbance (M) per grid point.",
            pts.iter().map(|g| g.frozen.grad_s.column(0).iter().copied().collect()).collect(),
        );
        b.table(
            "GRAD_K",
            "QP gradient constant (M) per grid point.",
            pts.iter().map(|g| g.frozen.grad_k.iter().copied().collect()).collect(),
        );
        // the reference uses grad_ref · Yr with Yr = the set point on every CLR row
        b.table(
            "GRAD_SP",
            "QP gradient per mil of clearance set point (M) per grid point.",
            pts.iter().map(|g| (0..m).map(|i| g.frozen.grad_ref.row(i).sum()).collect()).collect(),
        );
    }
    // the command over stage i, c_i = c_prev + a_i u'_prev + sum_j g_ij move_j, in
    // closed form: R-LPV integrates the rate, g_ij = Ts (i + 1 - j), a_i = Ts (i + 1);
    // Jacobian steps the command, g_ij = 1 for j <= i, a_i = 0
    let stroke_stages = crate::mpc_qp::command_stages(t.model_kind, p, m);
    let ts = t.sample_time_s;
    let rate_based = t.model_kind == ModelKind::Rlpv;
    b.table(
        "STROKE_MOVES",
        "Command of each stroke-bounded stage per move, c_i = c_prev + STROKE_RATE_i u'_prev + sum_j STROKE_MOVES_ij move_j (N_STROKE x M).",
        vec![stroke_stages
            .iter()
            .flat_map(|&i| (0..m).map(move |j| if j > i { 0.0 } else if rate_based { ts * (i + 1 - j) as f64 } else { 1.0 }))
            .collect()],
    );
    b.table(
        "STROKE_RATE",
        "Command of each stroke-bounded stage per unit last rate u'_prev (N_STROKE; zero for Jacobian).",
        vec![stroke_stages.iter().map(|&i| if rate_based { ts * (i + 1) as f64 } else { 0.0 }).collect()],
    );
    let rate_limit = t.rate_limit_mil_s;
    let n_clr_rows = p;
    let nc = crate::mpc_qp::row_count(t, true);
    let mut constants = vec![];
    let mut k =
        |name: &str, doc: &str, value: String| constants.push(Constant { name: name.into(), doc: doc.into(), value });
    k("SAMPLE_TIME_S", "Controller sample time [s].", lit(t.sample_time_s));
    k("CLEARANCE_LIMIT_MIL", "Blade-rub limit: minimum clearance [mil].", lit(t.clearance_limit_mil));
    k("CLEARANCE_SETPOINT_MIL", "Default clearance set point [mil].", lit(t.clearance_setpoint_mil));
    k("STROKE_MIN_MIL", "Actuator stroke lower limit [mil].", lit(t.stroke_min_mil));
    k("STROKE_MAX_MIL", "Actuator stroke upper limit [mil].", lit(t.stroke_max_mil));
    k(
        "RATE_LIMIT_MIL_S",
        "Actuator command rate limit [mil/s] (used only if rate-limit rows are present).",
        lit(rate_limit.unwrap_or(0.0)),
    );
    k("Q_CLEARANCE", "Weight on the clearance error [1/mil^2].", lit(t.q_predicted[0]));
    k("SLACK_QUADRATIC", "Quadratic slack penalty [1/mil^2].", lit(t.slack_quadratic));
    k("SLACK_LINEAR", "Linear slack penalty [1/mil].", lit(t.slack_linear));
    k(
        "PLA_FILTER_ALPHA",
        "Weight of a new PLA sample in the first-order PLA filter, Ts / (tau + Ts) (1 = raw PLA).",
        lit(t.pla_filter_alpha),
    );
    k(
        "SLACK_SCALE",
        "Scale of the slack variable: slack [mil] = SLACK_SCALE * x_slack, 1/sqrt(2 SLACK_QUADRATIC).",
        lit(1.0 / (2.0 * t.slack_quadratic).sqrt()),
    );
    // the input-fault policy (fault_policy.rs)
    let fp = &t.faults;
    k("PLA_MIN_PCT", "Plausible PLA, lower end [%].", lit(fp.pla_min_pct));
    k("PLA_MAX_PCT", "Plausible PLA, upper end [%].", lit(fp.pla_max_pct));
    k("PLA_MAX_STEP_PCT", "Largest accepted PLA change per elapsed sample [%].", lit(fp.pla_max_step_pct));
    k("SAFE_POSITION_MIL", "Safe-mode command [mil].", lit(fp.safe_position_mil));
    k("SAFE_RATE_MIL_S", "Rate of the ramp to the safe position [mil/s].", lit(fp.safe_rate_mil_s));
    let closure = "Assumed closure of the clearance while its probe is rejected [mil/s].";
    k("COAST_CLR_CLOSURE_MIL_S", closure, lit(fp.coast_clearance_closure_mil_s));
    let per_channel = "per measured channel (NY, output order)";
    b.table("PLAUSIBLE_MIN", &format!("Plausible lower bound {per_channel}."), vec![fp.plausible_min.to_vec()]);
    b.table("PLAUSIBLE_MAX", &format!("Plausible upper bound {per_channel}."), vec![fp.plausible_max.to_vec()]);
    b.table(
        "MAX_STEP",
        &format!("Largest accepted change per elapsed sample {per_channel}."),
        vec![fp.max_step.to_vec()],
    );
    Context {
        version: env!("CARGO_PKG_VERSION").into(),
        config_hash: config_hash(config),
        prefix: config.codegen.prefix.clone(),
        prefix_upper: config.codegen.prefix.to_uppercase(),
        real: match precision {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
        .into(),
        c_real: match precision {
            Precision::F64 => "double",
            Precision::F32 => "float",
        }
        .into(),
        model_kind: format!("{:?}", t.model_kind).to_lowercase(),
        prediction: format!("{:?}", t.prediction).to_lowercase(),
        rate_based: t.model_kind == ModelKind::Rlpv,
        scheduled,
        has_rate_limit: rate_limit.is_some(),
        nz,
        n,
        ny,
        ng,
        p,
        m,
        nq,
        nzv,
        nv: m + 1,
        nc,
        n_clr_rows,
        n_stroke: stroke_stages.len(),
        idx_xn2: XN2,
        idx_clr: CLR,
        idx_uact: UACT,
        max_iterations: config.codegen.max_iterations,
        fault_stale_samples: fp.stale_samples.map(|x| x.to_string()).join(", "),
        fault_safe_after_samples: fp.safe_after_samples,
        constants,
        tables: b.tables,
        state_names: t.estimator_state_names.clone(),
    }
}

/// Size of the C state struct with natural alignment (int 4 bytes, real 4
/// or 8, as on x86-64 and ARM EABI), field by field as `controller.h` and
/// `qp_types.h` declare it.
pub fn c_state_bytes(c: &Context, real: usize) -> usize {
    // (element size, count) in declaration order; a struct is laid out the same way
    fn layout(fields: &[(usize, usize)]) -> (usize, usize) {
        let (mut offset, mut align) = (0usize, 1usize);
        for &(size, count) in fields {
            let a = size;
            offset = offset.div_ceil(a) * a + size * count;
            align = align.max(a);
        }
        (offset.div_ceil(align) * align, align)
    }
    let (nz, nv, nc, nq, m) = (c.nz, c.nv, c.nc, c.nq, c.m);
    let nn = nv * nv;
    let active = layout(&[(4, 1), (4, nv), (real, nv)]);
    let workspace = layout(&[
        (real, nn),
        (real, nv),
        (real, nv),
        (real, nv),
        (real, nn),
        (real, nn),
        (real, nv),
        (real, nn),
        (real, nv),
        (real, nv),
        (real, nv),
        (real, nv),
        (4, nv),
        (4, 1),
        (1, nc),
        (real, nv),
        (real, nv),
        (real, nv),
        (real, nv),
        (real, nv),
        (real, nv),
        (real, nv),
    ]);
    // nested structs are placed at their own alignment, sized as a block
    let mut fields = vec![(4, 1), (real, nz), (real, nz), (real, 4)];
    let mut offset = layout(&fields).0;
    let place = |offset: usize, s: (usize, usize)| offset.div_ceil(s.1) * s.1 + s.0;
    offset = place(place(offset, active), workspace);
    // y_free, [theta,] hessian, gradient, rows, bounds, solution, [stage, moves],
    // then the input screening: last_good, last_raw, good_age, raw_run, pla_age/bad_samples/max_iterations
    fields = vec![(real, nq)];
    if c.scheduled {
        fields.push((real, nq * m));
    }
    fields.extend([(real, nv * nv), (real, nv), (real, nc * nv), (real, nc), (real, nv)]);
    if c.scheduled {
        fields.extend([(real, nz), (real, nz), (real, m * nz), (real, m * nz)]);
    }
    fields.extend([(real, c.ny), (real, c.ny), (4, c.ny), (4, c.ny), (4, 3)]);
    for (size, count) in fields {
        offset = offset.div_ceil(size) * size + size * count;
    }
    offset.div_ceil(real.max(4)) * real.max(4)
}

/// Emit every requested file for a config.
pub fn emit(config: &Config, t: &ControllerTables) -> Result<Emitted, askama::Error> {
    let prefix = &config.codegen.prefix;
    let mut files = vec![];
    let rust_ctx = context(config, t, false);
    let c_ctx = context(config, t, true);
    if config.codegen.languages.contains(&Language::C) {
        let h = CHeader { c: &c_ctx }.render()?;
        let c = CSource { c: &c_ctx }.render()?;
        files.push((format!("{prefix}.h"), h));
        files.push((format!("{prefix}.c"), c));
    }
    if config.codegen.languages.contains(&Language::Rust) {
        files.push((format!("{prefix}.rs"), RustModule { c: &rust_ctx }.render()?));
    }
    let bytes = |real: usize| DataBytes {
        table_bytes: rust_ctx.tables.iter().map(|t| t.bytes(real)).sum(),
        state_bytes: c_state_bytes(&rust_ctx, real),
    };
    let (f32, f64) = (bytes(4), bytes(8));
    let configured = if config.codegen.precision == Precision::F64 { f64 } else { f32 };
    let context_summary = serde_json::json!({
        "nz": rust_ctx.nz, "ny": rust_ctx.ny, "grid_points": rust_ctx.ng, "p": rust_ctx.p, "m": rust_ctx.m,
        "qp_variables": rust_ctx.nv, "qp_rows": rust_ctx.nc, "predicted_rows": rust_ctx.nq,
        "stroke_stages": rust_ctx.n_stroke,
    });
    let footprint = Footprint { table_bytes: configured.table_bytes, state_bytes: configured.state_bytes, f32, f64 };
    Ok(Emitted { files, footprint, context_summary })
}
