//! Tables → askama contexts → files. The emitters see only the
//! `ControllerTables` (plus the code-generation options of the config);
//! the Rust and the C templates print the same arrays, so they cannot
//! drift apart. Everything that depends only on the grid point is a table;
//! what depends only on the config is a constant.

use crate::config::{Config, Language, ModelKind, Precision, PredictionMode};
use crate::design::moves::MoveResponse;
use crate::design::tables::ControllerTables;
use crate::emit::c_structs;
use askama::Template;
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// One static table: `outer` grid points (1 for a config constant) of `inner` values each.
pub struct Table {
    /// Upper-case name (`GRID_RHO_RPM`); C prefixes it.
    pub name: String,
    /// What it holds, its shape and layout.
    pub doc: String,
    pub outer: usize,
    pub inner: usize,
    /// Printed literals, one string of comma-separated values per grid point.
    pub rows: Vec<String>,
}

impl Table {
    /// Bytes of the table in a precision.
    pub fn bytes(&self, real: usize) -> usize {
        self.outer * self.inner * real
    }
}

/// The augmented vector every matrix table multiplies:
/// x = [z (NZ); u; v; 1; set point], z the estimator state (or a stage or
/// move response), u the model input (or the held move), v the measured
/// disturbance (PLA rate or PLA). Matrices and vectors that act on the same
/// quantity are one table side by side over x (e.g. [A B_u B_v e]), so
/// one product does what several loops did and their zero columns cost nothing.
pub const X_EXTRA: usize = 4;

/// A matrix table (most act on x, rows × NX, NX = NZ + `X_EXTRA`), split by
/// what its entries do over the grid. Its product with a vector x is
///
///   T(rho) x = (1 − w) (V_s x) + w (V_{s+1} x) + F x + S x
///
/// with V the entries that change over the grid (a dense column-major block
/// per grid point: the two grid points' products are blended, not their
/// entries), F the entries that are the same at every grid point and fill a
/// block densely (stored once), and S the remaining entries that are the same
/// at every grid point (listed one by one). Entries that are zero at every
/// grid point are not stored.
pub struct Matrix {
    /// Upper-case name (`MODEL_ADVANCE`); C prefixes it.
    pub name: String,
    pub doc: String,
    /// Rows and columns of the matrix, and the rows of a product's output (the
    /// matrix rows and any pad rows a block's runs reach).
    pub rows: usize,
    pub stored_rows: usize,
    pub cols: usize,
    /// Rows of the output the varying block does not write (zeroed first), and their count.
    pub zero_rows: String,
    pub zero_count: usize,
    /// Entries that vary over the grid, one block per grid point.
    pub varying: Block,
    /// Entries equal at every grid point that fill a block densely, one block.
    pub fixed: Block,
    /// The other entries equal at every grid point, one by one.
    pub sparse: SparsePart,
}

/// A dense block of a matrix table: columns `col` × rows `row`, stored
/// column by column (`padded` values per column, the rows beyond `rows`
/// zero: the product takes eight rows at a time, which a compiler can keep
/// in registers and pair into SIMD operations).
pub struct Block {
    /// Rows and columns of the matrix the block covers.
    pub rows: usize,
    pub cols: usize,
    /// Stored rows per column (a multiple of 8, ≥ 8; 1 for an empty block) and stored columns
    /// (≥ 1: C has no empty arrays).
    pub padded: usize,
    pub stored_cols: usize,
    /// The rows are consecutive: the product writes each chunk of eight as a run
    /// (the pad rows continue the run, into pad rows of the matrix if need be).
    pub contiguous: bool,
    /// Printed matrix row of each stored row (`padded`; a pad row continues a consecutive run,
    /// else names the first row of its chunk) and matrix column of each column.
    pub row: String,
    pub col: String,
    /// Printed values: per grid point (1 for a fixed block), per column, `padded` values.
    pub values: Vec<Vec<String>>,
}

impl Block {
    /// Stored grid points: every grid point's for a varying block, one for a fixed block, and
    /// one for an empty block (no product reads it: one zero stands for it).
    pub fn grid_points(&self) -> usize {
        self.values.len()
    }

    fn bytes(&self, real: usize) -> usize {
        self.grid_points() * self.stored_cols * self.padded * real + 2 * (self.padded + self.stored_cols)
    }
}

/// Entries of a matrix table listed one by one, row by row: entry k sits
/// at row `row[k]`, column `col[k]`.
pub struct SparsePart {
    /// Entries, and stored entries (≥ 1: C has no empty arrays).
    pub count: usize,
    pub entries: usize,
    pub row: String,
    pub col: String,
    pub values: String,
}

impl Matrix {
    /// Bytes of the table in a precision: values plus u16 indices.
    pub fn bytes(&self, real: usize) -> usize {
        let s = &self.sparse;
        self.varying.bytes(real) + self.fixed.bytes(real) + s.entries * (real + 2 * 2) + 2 * self.zero_count.max(1)
    }

    /// Names of the C arrays that hold the table.
    pub fn c_arrays(&self) -> Vec<String> {
        [
            "VARYING",
            "VARYING_ROW",
            "VARYING_COL",
            "FIXED",
            "FIXED_ROW",
            "FIXED_COL",
            "SPARSE",
            "SPARSE_ROW",
            "SPARSE_COL",
            "ZERO_ROWS",
        ]
        .iter()
        .map(|part| format!("{}_{part}", self.name))
        .collect()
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
    /// The move part of the QP rows (−Θ) changes between steps: scheduled (unless `theta_fixed`), or a frozen Θ that varies over the grid.
    pub move_response_varies: bool,
    /// The QP Hessian changes between steps: scheduled (unless `theta_fixed`), or a frozen H that varies over the grid.
    pub hessian_varies: bool,
    /// PLA goes through the first-order filter (its weight is below 1).
    pub pla_filtered: bool,
    /// Scheduled mode: a move's response never meets an entry of MODEL_ADVANCE that varies
    /// over the grid (`design::moves`), so its stages need only the fixed entries.
    pub moves_skip_varying: bool,
    /// Scheduled mode: nor does its clearance output, so the response to the moves Θ (and H)
    /// is the same along any schedule: computed once, when the estimator starts.
    pub theta_fixed: bool,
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
    /// Stages whose command the stroke rows bound (`QpLayout::stroke`).
    pub n_stroke: usize,
    pub idx_xn2: usize,
    pub idx_clr: usize,
    pub idx_uact: usize,
    /// The estimator state that is the clearance estimate, if one is (`ControllerTables::output_state`).
    pub clr_estimate_state: Option<usize>,
    pub max_iterations: usize,
    /// Input-fault policy counts: stale run lengths (NY, comma-separated) and
    /// the bad samples before safe mode.
    pub fault_stale_samples: String,
    /// Whether any channel has stale detection on (else the raw-run tracking is skipped).
    pub stale_detection: bool,
    pub fault_safe_after_samples: u32,
    pub constants: Vec<Constant>,
    pub tables: Vec<Table>,
    pub matrices: Vec<Matrix>,
    /// Length of the augmented vector x (see `X_EXTRA`).
    pub nx: usize,
    pub state_names: Vec<String>,
    /// Every table and matrix dense (what `<prefix>.tables.json` prints), and
    /// that file's FNV-1a hash, printed in the headers (set by `emit`, which
    /// writes the file once for both languages).
    pub dense: Vec<Dense>,
    pub tables_json_hash: String,
    /// The caller-owned C structs, field by field (`c_structs`).
    pub active_set_fields: Vec<c_structs::Line>,
    pub workspace_fields: Vec<c_structs::Line>,
    pub state_fields: Vec<c_structs::Line>,
}

impl Context {
    /// The sizes the C struct lists depend on.
    pub fn struct_dims(&self) -> c_structs::Dims {
        c_structs::Dims {
            nz: self.nz,
            ny: self.ny,
            nq: self.nq,
            m: self.m,
            nv: self.nv,
            nc: self.nc,
            scheduled: self.scheduled,
        }
    }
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
    /// The controller FMU's text parts, when `codegen.languages` has "fmu".
    pub fmu: Option<crate::emit::fmu::FmuSources>,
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
    matrices: Vec<Matrix>,
    /// Every table and matrix as the design gave it, dense, for `<prefix>.tables.json`.
    dense: Vec<Dense>,
}

/// One table or matrix before it is split and printed: per grid point, its
/// rows, and (for a matrix) the names of its rows and of the vector its columns multiply.
pub struct Dense {
    pub name: String,
    pub doc: String,
    pub rows: Vec<String>,
    pub cols: Vec<String>,
    pub per_point: Vec<Vec<Vec<f64>>>,
}

/// Row and column names of a matrix table.
type Labels = (Vec<String>, Vec<String>);

fn index(k: usize) -> u16 {
    u16::try_from(k).expect("config::MAX_HORIZON_P and the model size bound every table below 65 536 entries")
}

fn join<T: ToString>(v: impl IntoIterator<Item = T>) -> String {
    v.into_iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ")
}

/// Printed matrix row of each of `padded` stored rows: a pad row continues a
/// consecutive run, else it names the first row of its chunk of eight.
fn pad_rows(rows: &[usize], padded: usize, contiguous: bool) -> String {
    let last_chunk = rows.len().saturating_sub(1) / 8 * 8;
    let pad = |r: usize| if contiguous { rows[0] + r } else { rows.get(last_chunk).copied().unwrap_or(0) };
    join((0..padded).map(|r| index(rows.get(r).copied().unwrap_or_else(|| pad(r)))))
}

/// Sorted distinct rows and columns of some entries.
fn span(entries: &[(usize, usize)]) -> (Vec<usize>, Vec<usize>) {
    let mut rows: Vec<usize> = entries.iter().map(|e| e.0).collect();
    let mut cols: Vec<usize> = entries.iter().map(|e| e.1).collect();
    for v in [&mut rows, &mut cols] {
        v.sort_unstable();
        v.dedup();
    }
    (rows, cols)
}

impl Builder {
    fn lit(&self, v: f64) -> String {
        literal(v, self.precision, self.c)
    }

    fn table(&mut self, name: &str, doc: &str, per_point: Vec<Vec<f64>>) {
        let dense = per_point.iter().map(|v| vec![v.clone()]).collect();
        self.dense.push(Dense { name: name.into(), doc: doc.into(), rows: vec![], cols: vec![], per_point: dense });
        let inner = per_point.first().map_or(0, |v| v.len());
        let rows = per_point.iter().map(|v| join(v.iter().map(|x| self.lit(*x)))).collect();
        self.tables.push(Table { name: name.into(), doc: doc.into(), outer: per_point.len(), inner, rows });
    }

    /// A dense block over `rows` × `cols` holding `value(point, i, j)` per
    /// point (zero where `value` gives none), column-major, rows padded to a multiple of 8.
    fn block(
        &self,
        rows: &[usize],
        cols: &[usize],
        points: &[&DMatrix<f64>],
        keep: impl Fn(usize, usize) -> bool,
    ) -> Block {
        let empty = rows.is_empty() || cols.is_empty();
        let padded = if empty { 1 } else { rows.len().div_ceil(8) * 8 };
        let stored_cols = cols.len().max(1);
        let points = if empty { &points[..points.len().min(1)] } else { points };
        let values = points
            .iter()
            .map(|m| {
                (0..stored_cols)
                    .map(|jj| {
                        join((0..padded).map(|r| match (rows.get(r), cols.get(jj)) {
                            (Some(&i), Some(&j)) if keep(i, j) => self.lit(m[(i, j)]),
                            _ => self.lit(0.0),
                        }))
                    })
                    .collect()
            })
            .collect();
        // consecutive rows: the pad rows continue them (the product writes the chunk as a
        // run); otherwise a pad row names the first row of its chunk (written last)
        let contiguous = !rows.is_empty() && rows.windows(2).all(|p| p[1] == p[0] + 1);
        Block {
            rows: rows.len(),
            cols: cols.len(),
            padded,
            stored_cols,
            contiguous,
            row: pad_rows(rows, padded, contiguous),
            col: join((0..stored_cols).map(|j| cols.get(j).map_or(0, |&c| index(c)))),
            values,
        }
    }

    /// The same block with its rows written one by one (not as runs).
    fn block_scattered(&self, b: &Block, rows: &[usize]) -> Block {
        Block {
            contiguous: false,
            row: pad_rows(rows, b.padded, false),
            values: b.values.clone(),
            col: b.col.clone(),
            ..*b
        }
    }

    /// A matrix per grid point, split by what its entries do over the grid
    /// (see `Matrix`): the rows and columns holding an entry that varies span
    /// the varying block (the other nonzero entries inside that span ride
    /// along in it); of the remaining nonzero entries, equal at every grid
    /// point, those in the columns that hold at least half as many as the
    /// fullest form the fixed block if they fill it at least half, the others
    /// are listed one by one. Entries zero at every grid point cost neither
    /// flash nor a multiply.
    fn matrix(&mut self, name: &str, doc: &str, labels: Labels, per_point: &[DMatrix<f64>]) {
        self.matrix_into(name, doc, labels, per_point, true);
    }

    /// `matrix`, with `pad_rows` false when the product's output is exactly the
    /// matrix rows (the state): no block run may then reach past them.
    fn matrix_into(&mut self, name: &str, doc: &str, labels: Labels, per_point: &[DMatrix<f64>], pad_rows: bool) {
        let Some(first) = per_point.first() else { return };
        let dense = per_point.iter().map(|m| m.row_iter().map(|r| r.iter().copied().collect()).collect()).collect();
        let (rows, cols) = labels;
        self.dense.push(Dense { name: name.into(), doc: doc.into(), rows, cols, per_point: dense });
        let (rows, cols) = first.shape();
        let points: Vec<&DMatrix<f64>> = per_point.iter().collect();
        let entries = (0..rows).flat_map(|i| (0..cols).map(move |j| (i, j)));
        let varies = |(i, j): (usize, usize)| points.iter().any(|m| m[(i, j)] != first[(i, j)]);
        let (v_rows, v_cols) = span(&entries.clone().filter(|&e| varies(e)).collect::<Vec<_>>());
        let in_varying = |(i, j): (usize, usize)| v_rows.contains(&i) && v_cols.contains(&j);
        let fixed: Vec<(usize, usize)> =
            entries.filter(|&(i, j)| first[(i, j)] != 0.0 && !in_varying((i, j))).collect();
        // the fixed block: the columns holding at least half as many fixed entries as the
        // fullest column, if their entries fill at least half of the block they span
        let (_, f_cols) = span(&fixed);
        let in_column = |j: usize| fixed.iter().filter(|e| e.1 == j).count();
        let most = f_cols.iter().map(|&j| in_column(j)).max().unwrap_or(0);
        let (mut block_fixed, mut sparse): (Vec<_>, Vec<_>) = fixed.iter().partition(|e| 2 * in_column(e.1) >= most);
        let (bf_rows, bf_cols) = span(&block_fixed);
        if 2 * block_fixed.len() < bf_rows.len() * bf_cols.len() {
            sparse = fixed.clone();
            block_fixed.clear();
        }
        let (bf_rows, bf_cols) = span(&block_fixed);
        let mut varying = self.block(&v_rows, &v_cols, &points, |i, j| in_varying((i, j)));
        let mut fixed_block = self.block(&bf_rows, &bf_cols, &points[..1], |i, j| block_fixed.contains(&(i, j)));
        if !pad_rows {
            for (b, r) in [(&mut varying, &v_rows), (&mut fixed_block, &bf_rows)] {
                if b.contiguous && r[0] + b.padded > rows {
                    *b = self.block_scattered(b, r);
                }
            }
        }
        let sparse = SparsePart {
            count: sparse.len(),
            entries: sparse.len().max(1),
            row: if sparse.is_empty() { "0".into() } else { join(sparse.iter().map(|e| index(e.0))) },
            col: if sparse.is_empty() { "0".into() } else { join(sparse.iter().map(|e| index(e.1))) },
            values: if sparse.is_empty() {
                self.lit(0.0)
            } else {
                join(sparse.iter().map(|&(i, j)| self.lit(first[(i, j)])))
            },
        };
        // a block written as runs may reach past the last row: the product's output holds
        // those pad rows too; the varying block writes its rows, the rows it does not write
        // are zeroed first
        let run_end = |b: &Block, rows: &[usize]| if b.contiguous { rows[0] + b.padded } else { 0 };
        let stored_rows = rows.max(run_end(&varying, &v_rows)).max(run_end(&fixed_block, &bf_rows));
        let written: Vec<usize> =
            if varying.contiguous { (v_rows[0]..v_rows[0] + varying.padded).collect() } else { v_rows.clone() };
        let zero: Vec<usize> = (0..stored_rows).filter(|i| !written.contains(i)).collect();
        self.matrices.push(Matrix {
            name: name.into(),
            doc: doc.into(),
            rows,
            stored_rows,
            cols,
            varying,
            fixed: fixed_block,
            sparse,
            zero_count: zero.len(),
            zero_rows: if zero.is_empty() { "0".into() } else { join(zero.iter().map(|&i| index(i))) },
        });
    }
}

/// Place blocks side by side: each (first column, matrix) at its column offset in a `rows` × `cols` matrix.
fn side_by_side(rows: usize, cols: usize, parts: &[(usize, &DMatrix<f64>)]) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(rows, cols);
    for &(at, part) in parts {
        m.view_mut((0, at), part.shape()).copy_from(part);
    }
    m
}

/// A stable 64-bit FNV-1a hash of the config text as TOML (every field
/// spelled out), printed in hex: the same design gives the same hash.
///
/// Which files are written, and where (`codegen.languages`,
/// `codegen.fmi_version`, `codegen.out_dir`), is left out: the C module an
/// FMU carries is the same file, hash and all, as the one written beside it.
pub fn config_hash(config: &Config) -> String {
    let mut controller = config.clone();
    let defaults = crate::config::CodegenConfig::default();
    controller.codegen.languages = defaults.languages;
    controller.codegen.fmi_version = defaults.fmi_version;
    controller.codegen.out_dir = defaults.out_dir;
    crate::emit::files::fnv1a64(&controller.to_toml())
}

/// `<prefix>.tables.json`: every table and matrix the emitted arrays hold,
/// dense, per grid point, in f64 (the f32 arrays hold these rounded), with
/// the names and units of the vectors they act on. One matrix row per line,
/// so that it reads and diffs by eye.
fn tables_json(config: &Config, t: &ControllerTables, dense: &[Dense]) -> String {
    let mut out = String::from("{\n");
    out += &format!("  \"generator\": {},\n", json(&format!("mpcgen {}", env!("CARGO_PKG_VERSION"))));
    out += &format!("  \"config_hash\": {},\n", json(&config_hash(config)));
    out += &format!("  \"prefix\": {},\n", json(&config.codegen.prefix));
    out += &format!("  \"model_kind\": {},\n", json(&format!("{:?}", t.model_kind).to_lowercase()));
    out += &format!("  \"prediction\": {},\n", json(&format!("{:?}", t.prediction).to_lowercase()));
    out += &format!(
        "  \"layout\": {},\n",
        json(
            "Each entry is one emitted table or matrix, dense: per_point[g][i][j] is row i, column j at \
               grid point g (one point for a constant). rows and cols name what the rows hold and the vector \
               the columns multiply (x = [estimator state; last input; measured disturbance; 1; set point]). \
               The emitted arrays store the same values split by what they do over the grid (see the .c file's \
               header); values here are f64, an f32 controller holds them rounded to f32."
        )
    );
    out += "  \"tables\": [\n";
    for (k, d) in dense.iter().enumerate() {
        out += &format!("    {{\"name\": {}, \"doc\": {},\n", json(&d.name), json(&d.doc));
        out += &format!("     \"rows\": {},\n     \"cols\": {},\n", json(&d.rows), json(&d.cols));
        out += "     \"per_point\": [\n";
        for (g, point) in d.per_point.iter().enumerate() {
            out += "      [\n";
            for (i, row) in point.iter().enumerate() {
                out += &format!("       {}{}\n", json(row), if i + 1 < point.len() { "," } else { "" });
            }
            out += &format!("      ]{}\n", if g + 1 < d.per_point.len() { "," } else { "" });
        }
        out += &format!("     ]}}{}\n", if k + 1 < dense.len() { "," } else { "" });
    }
    out += "  ]\n}\n";
    out
}

/// JSON text of a value (strings, numbers and arrays of them).
fn json<T: Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "null".into())
}

/// Build the template context for one language.
pub fn context(config: &Config, t: &ControllerTables, c_language: bool) -> Context {
    let precision = config.codegen.precision;
    let lit = |v: f64| literal(v, precision, c_language);
    let mut b = Builder { precision, c: c_language, tables: vec![], matrices: vec![], dense: vec![] };
    let (nz, n, ny, ng, p, m) = (t.nz, t.n, t.ny, t.points.len(), t.p, t.m);
    let nzv = nz + 1;
    let nq = p;
    let pts = &t.points;
    b.table(
        "GRID_RHO_RPM",
        "Scheduling grid: equilibrium fan speed XN2 [rpm] of each linearisation point, increasing.",
        vec![t.grid_rho_rpm.clone()],
    );
    // the augmented vector x = [z; u; v; 1; set point] (see X_EXTRA)
    let nx = nz + X_EXTRA;
    let (x_u, x_v, x_one, x_sp) = (nz, nz + 1, nz + 2, nz + 3);
    let column = |v: &DVector<f64>| DMatrix::from_column_slice(v.len(), 1, v.as_slice());
    // the names (with units) of what the matrices' rows hold and their columns multiply
    let moves: Vec<String> = (0..m)
        .map(|j| match t.model_kind {
            ModelKind::Rlpv => format!("move_{j}_mil_s (change of the command rate)"),
            ModelKind::Jacobian => format!("move_{j}_mil (command step)"),
        })
        .collect();
    let (u_name, v_name) = match t.model_kind {
        ModelKind::Rlpv => ("u_last: command rate u' [mil/s]", "v: PLA rate [%/s]"),
        ModelKind::Jacobian => ("u_last: command [mil]", "v: PLA [%]"),
    };
    let z_names = t.estimator_state_names.clone();
    let x_names: Vec<String> =
        z_names.iter().cloned().chain([u_name.into(), v_name.into(), "one".into(), "setpoint_mil".into()]).collect();
    let clr: Vec<String> = (1..=p).map(|i| format!("clr_{i}_mil")).collect();
    let advance: Vec<DMatrix<f64>> = pts
        .iter()
        .map(|g| {
            let d = &g.discrete;
            side_by_side(nz, nx, &[(0, &d.a), (x_u, &d.b_u), (x_v, &d.b_v), (x_one, &column(&d.e))])
        })
        .collect();
    b.matrix_into(
        "MODEL_ADVANCE",
        "Time update [A B_u B_v e] (NZ x NX) per grid point: z+ = A z + B_u u + B_v v + e, x = [z; u; v; 1; -] \
         (u = command rate u' [mil/s] for R-LPV, command [mil] for Jacobian; v = PLA rate [%/s] for R-LPV, PLA [%] for Jacobian).",
        (z_names.clone(), x_names.clone()),
        &advance,
        false,
    );
    let output: Vec<DMatrix<f64>> = pts
        .iter()
        .map(|g| {
            let d = &g.discrete;
            side_by_side(ny, nx, &[(0, &d.c), (x_u, &d.d_u), (x_v, &d.d_v), (x_one, &column(&d.f))])
        })
        .collect();
    // scheduled mode: what a move's response meets (the clearance actuator does not drive the
    // engine states in the shipped models, so it meets only entries fixed over the grid)
    let MoveResponse { skips_varying: moves_skip_varying, theta_fixed } = t.move_response;
    b.matrix(
        "MODEL_OUTPUT",
        "Outputs [C D_u D_v f] (NY x NX) per grid point: y = C z + D_u u + D_v v + f, x = [z; u; v; 1; -].",
        (t.output_names.clone(), x_names.clone()),
        &output,
    );
    b.matrix(
        "KALMAN_M",
        "Steady-state Kalman measurement-update gain M (NZ x NY) per grid point: z_k|k = z_k|k-1 + M (y - y_predicted).",
        (z_names.clone(), t.output_names.clone()),
        &pts.iter().map(|g| g.kalman.gain.clone()).collect::<Vec<_>>(),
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
        let (move_cost_hessian, move_cost_rate) = t.layout.move_cost();
        b.table(
            "MOVE_COST_H",
            "Move cost added to the Hessian, 2R plus the R-LPV command-step cost (M x M, row-major).",
            vec![flat_rows(&move_cost_hessian)],
        );
        b.table(
            "MOVE_COST_F",
            "Move cost gradient per unit last rate u'_{k-1} (M; zero for Jacobian).",
            vec![move_cost_rate.iter().copied().collect()],
        );
    } else {
        // the free clearance and the QP gradient both act on z = [estimate; last input]: one table
        // (the reference uses grad_ref · Yr with Yr = the set point on every CLR row)
        b.matrix(
            "PREDICTION",
            "Frozen prediction and QP gradient ((NQ + M) x NX) per grid point, x = [z; u_prev; v; 1; set point]: \
             rows 0 .. NQ-1 the free clearance CLR_1 .. CLR_P = Psi [z; u_prev] + Phi v + K, \
             rows NQ .. NQ+M-1 the QP gradient over the moves G_z [z; u_prev] + G_s v + g_k + G_r set point.",
            (clr.iter().cloned().chain(moves.iter().map(|m| format!("gradient over {m}"))).collect(), x_names.clone()),
            &pts.iter()
                .map(|g| {
                    let f = &g.frozen;
                    let grad_sp = DMatrix::from_fn(m, 1, |i, _| f.grad_ref.row(i).sum());
                    let free = side_by_side(nq, nx, &[(0, &f.psi), (x_v, &f.phi), (x_one, &column(&f.k))]);
                    let grad = side_by_side(
                        m,
                        nx,
                        &[(0, &f.grad_z), (x_v, &f.grad_s), (x_one, &column(&f.grad_k)), (x_sp, &grad_sp)],
                    );
                    let mut both = DMatrix::zeros(nq + m, nx);
                    both.rows_mut(0, nq).copy_from(&free);
                    both.rows_mut(nq, m).copy_from(&grad);
                    both
                })
                .collect::<Vec<_>>(),
        );
        b.matrix(
            "THETA",
            "Frozen prediction: clearance response to the moves Theta (NQ x M) per grid point.",
            (clr.clone(), moves.clone()),
            &pts.iter().map(|g| g.frozen.theta.clone()).collect::<Vec<_>>(),
        );
        b.matrix(
            "HESS",
            "QP Hessian over the moves 2(Theta' Q Theta + R) plus the command-step cost (M x M) per grid point.",
            (moves.clone(), moves.clone()),
            &pts.iter().map(|g| g.frozen.hessian.clone()).collect::<Vec<_>>(),
        );
    }
    // the command over stage i, c_i = c_prev + a_i u'_prev + sum_j g_ij move_j (the layout's stroke maps)
    let stroke = &t.layout.stroke;
    b.table(
        "STROKE_MOVES",
        "Command of each stroke-bounded stage per move, c_i = c_prev + STROKE_RATE_i u'_prev + sum_j STROKE_MOVES_ij move_j (N_STROKE x M).",
        vec![stroke.iter().flat_map(|s| s.moves.iter().copied()).collect()],
    );
    b.table(
        "STROKE_RATE",
        "Command of each stroke-bounded stage per unit last rate u'_prev (N_STROKE; zero for Jacobian).",
        vec![stroke.iter().map(|s| s.rate).collect()],
    );
    let rate_limit = t.rate_limit_mil_s;
    let n_clr_rows = p;
    let nc = t.layout.rows(true);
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
        lit(t.layout.slack_scale),
    );
    // the input-fault policy (design::fault_policy)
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
    let mut context = Context {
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
        move_response_varies: (scheduled && !theta_fixed)
            || b.matrices.iter().any(|t| t.name == "THETA" && t.varying.cols > 0),
        pla_filtered: t.pla_filter_alpha < 1.0,
        moves_skip_varying,
        theta_fixed: scheduled && theta_fixed,
        hessian_varies: (scheduled && !theta_fixed)
            || b.matrices.iter().any(|t| t.name == "HESS" && t.varying.cols > 0),
        nz,
        n,
        ny,
        ng,
        p,
        m,
        nq,
        nzv,
        nx: nz + X_EXTRA,
        nv: m + 1,
        nc,
        n_clr_rows,
        n_stroke: stroke.len(),
        idx_xn2: t.schedule,
        idx_clr: t.clearance,
        idx_uact: t.command_echo,
        clr_estimate_state: t.output_state(t.clearance),
        max_iterations: config.codegen.max_iterations,
        fault_stale_samples: fp.stale_samples.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", "),
        stale_detection: fp.stale_samples.iter().any(|&n| n > 0),
        fault_safe_after_samples: fp.safe_after_samples,
        constants,
        tables: std::mem::take(&mut b.tables),
        matrices: std::mem::take(&mut b.matrices),
        state_names: t.estimator_state_names.clone(),
        active_set_fields: vec![],
        workspace_fields: vec![],
        state_fields: vec![],
        dense: std::mem::take(&mut b.dense),
        tables_json_hash: String::new(),
    };
    let (d, prefix) = (context.struct_dims(), &config.codegen.prefix);
    context.active_set_fields = c_structs::lines(&c_structs::active_set(d), prefix);
    context.workspace_fields = c_structs::lines(&c_structs::workspace(d), prefix);
    context.state_fields = c_structs::lines(&c_structs::state(d), prefix);
    context
}

/// A text file as it is written: exactly one final newline (strict C
/// compilers reject a missing one under `-pedantic -Werror`; templates end
/// however their last tag leaves them).
pub fn one_final_newline(text: String) -> String {
    let mut t = text.trim_end_matches(['\n', '\r', ' ', '\t']).to_string();
    t.push('\n');
    t
}

/// Emit every requested file for a config.
pub fn emit(config: &Config, t: &ControllerTables) -> Result<Emitted, askama::Error> {
    let prefix = &config.codegen.prefix;
    let mut files = vec![];
    let (mut rust_ctx, mut c_ctx) = (context(config, t, false), context(config, t, true));
    // one companion for both languages, its hash in both headers
    let json = tables_json(config, t, &rust_ctx.dense);
    rust_ctx.tables_json_hash = crate::emit::files::fnv1a64(&json);
    c_ctx.tables_json_hash = rust_ctx.tables_json_hash.clone();
    let languages = &config.codegen.languages;
    let mut fmu = None;
    if languages.contains(&Language::C) || languages.contains(&Language::Fmu) {
        let h = (format!("{prefix}.h"), one_final_newline(CHeader { c: &c_ctx }.render()?));
        let c = (format!("{prefix}.c"), one_final_newline(CSource { c: &c_ctx }.render()?));
        if languages.contains(&Language::Fmu) {
            fmu = Some(crate::emit::fmu::sources(config, t, [&h, &c])?);
        }
        if languages.contains(&Language::C) {
            files.extend([h, c]);
        }
    }
    if config.codegen.languages.contains(&Language::Rust) {
        files.push((format!("{prefix}.rs"), one_final_newline(RustModule { c: &rust_ctx }.render()?)));
    }
    files.push((format!("{prefix}.tables.json"), json));
    let bytes = |real: usize| DataBytes {
        table_bytes: rust_ctx.tables.iter().map(|t| t.bytes(real)).sum::<usize>()
            + rust_ctx.matrices.iter().map(|t| t.bytes(real)).sum::<usize>()
            // STALE_SAMPLES: one 32-bit count per output, whatever the precision
            + rust_ctx.ny * std::mem::size_of::<u32>(),
        state_bytes: crate::emit::c_structs::state_bytes(rust_ctx.struct_dims(), real),
    };
    let (f32, f64) = (bytes(4), bytes(8));
    let configured = if config.codegen.precision == Precision::F64 { f64 } else { f32 };
    let context_summary = serde_json::json!({
        "nz": rust_ctx.nz, "ny": rust_ctx.ny, "grid_points": rust_ctx.ng, "p": rust_ctx.p, "m": rust_ctx.m,
        "qp_variables": rust_ctx.nv, "qp_rows": rust_ctx.nc, "predicted_rows": rust_ctx.nq,
        "stroke_stages": rust_ctx.n_stroke,
    });
    let footprint = Footprint { table_bytes: configured.table_bytes, state_bytes: configured.state_bytes, f32, f64 };
    Ok(Emitted { files, fmu, footprint, context_summary })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_model_keeps_the_moves_away_from_the_varying_entries() {
        // the shipped configs in scheduled mode take the cheap move path and a fixed Theta
        for name in ["transient-hydraulic", "flight-hydraulic", "flight-thermal-fast"] {
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs").join(format!("{name}.toml"));
            let mut cfg = Config::load(&path).unwrap();
            cfg.model.prediction = PredictionMode::Scheduled;
            let t = ControllerTables::build(&cfg, cfg.model.kind).unwrap();
            let c = context(&cfg, &t, true);
            assert!(c.moves_skip_varying && c.theta_fixed, "{name}");
            assert!(!c.hessian_varies && !c.move_response_varies, "{name}: H and -Theta are written once");
        }
    }

    fn numbers(s: &str) -> Vec<f64> {
        s.split(", ").map(|v| v.parse().unwrap()).collect()
    }

    /// Every entry of grid point g as the parts of a matrix table store it.
    fn reassemble(t: &Matrix, g: usize) -> DMatrix<f64> {
        let mut m = DMatrix::zeros(t.rows, t.cols);
        for (b, point) in [(&t.varying, g), (&t.fixed, 0)] {
            let (rows, cols) = (numbers(&b.row), numbers(&b.col));
            let point = point.min(b.grid_points() - 1);
            for (j, column) in b.values[point].iter().enumerate().take(b.cols) {
                for (r, v) in numbers(column).iter().enumerate().take(b.rows) {
                    m[(rows[r] as usize, cols[j] as usize)] += v;
                }
            }
        }
        let (rows, cols, values) = (numbers(&t.sparse.row), numbers(&t.sparse.col), numbers(&t.sparse.values));
        for k in 0..t.sparse.count {
            m[(rows[k] as usize, cols[k] as usize)] += values[k];
        }
        m
    }

    #[test]
    fn matrix_tables_store_every_entry_once_split_by_what_it_does_over_the_grid() {
        // a 3 x 2 dense block that varies, a fixed column over the same rows, a
        // fixed scattered entry, zeros elsewhere
        let point = |g: f64| {
            let mut m = DMatrix::zeros(5, 6);
            let varying = [(0, 0, 1.0 + g), (0, 1, 2.0), (1, 0, 3.0), (1, 1, 4.0 * g), (2, 0, 5.0 - g), (2, 1, 6.0)];
            let fixed = [(0, 3, 7.0), (1, 3, 7.5), (2, 3, 8.0), (4, 5, 9.0)];
            for (i, j, v) in varying.into_iter().chain(fixed) {
                m[(i, j)] = v;
            }
            m
        };
        let points = vec![point(0.0), point(0.5), point(2.0)];
        let mut b = Builder { precision: Precision::F64, c: true, tables: vec![], matrices: vec![], dense: vec![] };
        b.matrix("T", "test", (vec![], vec![]), &points);
        let t = &b.matrices[0];
        // the varying block spans rows 0..2 and columns 0..1 (the fixed 2.0 rides along)
        assert_eq!((t.varying.rows, t.varying.cols, t.varying.padded, t.varying.values.len()), (3, 2, 8, 3));
        // the fixed column 3 fills its span: a fixed block; the lone 9.0 is listed
        assert_eq!((t.fixed.rows, t.fixed.cols, t.fixed.values.len()), (3, 1, 1));
        assert_eq!((t.sparse.count, numbers(&t.sparse.values)), (1, vec![9.0]));
        for (g, m) in points.iter().enumerate() {
            assert_eq!(&reassemble(t, g), m, "grid point {g}");
        }
        // rows 0..2 are consecutive: the blocks write runs of eight, so a product's output
        // holds 8 rows, all of them written by the varying block (none zeroed first)
        assert!(t.varying.contiguous && t.fixed.contiguous);
        assert_eq!((t.stored_rows, t.zero_count, numbers(&t.varying.row)), (8, 0, (0..8).map(f64::from).collect()));
        // flash: 3 points x 2 columns x 8 rows + 1 x 1 x 8 + one listed entry, their u16
        // indices, one (unused) zero-row index
        assert_eq!(t.bytes(8), (48 + 8 + 1) * 8 + 2 * (8 + 2) + 2 * (8 + 1) + 2 * 2 + 2);
    }

    #[test]
    fn a_block_without_entries_stores_one_zero() {
        // every entry equal at every grid point: the varying block is empty
        let point = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let points = vec![point.clone(), point.clone(), point];
        let mut b = Builder { precision: Precision::F64, c: true, tables: vec![], matrices: vec![], dense: vec![] };
        b.matrix("T", "test", (vec![], vec![]), &points);
        let t = &b.matrices[0];
        let v = &t.varying;
        assert_eq!((v.rows, v.cols, v.grid_points(), v.stored_cols, v.padded), (0, 0, 1, 1, 1));
        assert_eq!((v.values.len(), numbers(&v.values[0][0])), (1, vec![0.0]));
        assert_eq!(v.bytes(8), 8 + 2 * (1 + 1));
        for (g, m) in points.iter().enumerate() {
            assert_eq!(&reassemble(t, g), m, "grid point {g}");
        }
    }

    #[test]
    fn a_table_that_writes_the_state_never_pads_past_its_rows() {
        // a varying block on the last three rows of five: as runs it would reach row 8
        let point = |g: f64| {
            let mut m = DMatrix::zeros(5, 2);
            for i in 2..5 {
                m[(i, 0)] = 1.0 + g * i as f64;
            }
            m[(0, 1)] = 3.0;
            m
        };
        let points = vec![point(0.0), point(1.0)];
        let mut b = Builder { precision: Precision::F64, c: true, tables: vec![], matrices: vec![], dense: vec![] };
        b.matrix_into("T", "test", (vec![], vec![]), &points, false);
        let t = &b.matrices[0];
        // rows written one by one, the pad rows naming the chunk's first row (written last)
        assert!(!t.varying.contiguous);
        assert_eq!(numbers(&t.varying.row), vec![2.0, 3.0, 4.0, 2.0, 2.0, 2.0, 2.0, 2.0]);
        assert_eq!((t.stored_rows, t.zero_count, numbers(&t.zero_rows)), (5, 2, vec![0.0, 1.0]));
        for (g, m) in points.iter().enumerate() {
            assert_eq!(&reassemble(t, g), m, "grid point {g}");
        }
    }
}
