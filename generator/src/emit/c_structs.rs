//! The caller-owned C structs (`<prefix>_qp_active_set`, `<prefix>_qp_workspace`,
//! `<prefix>_state`) as field lists: the header templates print these lists,
//! and the manifest's `state_bytes` is laid out from the same lists, so the
//! reported RAM cannot drift from the declared struct.

/// The element type of a field.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Elem {
    /// `<prefix>_real` (the controller's) or `<prefix>_qp_real` (the QP's): the same C type.
    Real,
    QpReal,
    Int,
    Unsigned,
    Bool,
    /// The nested structs `<prefix>_qp_active_set` and `<prefix>_qp_workspace`.
    ActiveSet,
    Workspace,
}

/// One field: element type, name, array dimensions (C macro names after the
/// prefix, with their values), and a comment.
#[derive(Clone, Debug)]
pub struct Field {
    pub elem: Elem,
    pub name: &'static str,
    pub dims: Vec<(&'static str, usize)>,
    pub comment: &'static str,
}

/// A printed declaration line: `decl;` and its comment (empty: none).
pub struct Line {
    pub decl: String,
    pub comment: &'static str,
}

fn field(elem: Elem, name: &'static str, dims: &[(&'static str, usize)], comment: &'static str) -> Field {
    Field { elem, name, dims: dims.to_vec(), comment }
}

/// The sizes the struct lists depend on.
#[derive(Clone, Copy, Debug)]
pub struct Dims {
    pub nz: usize,
    pub ny: usize,
    pub nq: usize,
    pub m: usize,
    pub nv: usize,
    pub nc: usize,
    pub scheduled: bool,
}

/// `<prefix>_qp_active_set`: the working set a warm start carries over.
pub fn active_set(d: Dims) -> Vec<Field> {
    let nv = ("QP_NV_MAX", d.nv);
    vec![field(Elem::Int, "n", &[], ""), field(Elem::Int, "idx", &[nv], ""), field(Elem::QpReal, "lambda", &[nv], "")]
}

/// `<prefix>_qp_workspace`: the QP's scratch memory.
pub fn workspace(d: Dims) -> Vec<Field> {
    let (nv, nn, nc) = (("QP_NV_MAX", d.nv), ("QP_NN", d.nv * d.nv), ("QP_NC_MAX", d.nc));
    let r = |name, dim, comment| field(Elem::QpReal, name, &[dim], comment);
    vec![
        r("lh", nn, "L of H, strict lower part, stride QP_NV_MAX"),
        r("dh", nv, "D of H"),
        r("dinv", nv, ""),
        r("zu", nv, "unconstrained minimiser"),
        r("m", nn, "slot k: m_k = L^-1 g_k"),
        r("u", nn, "slot k: u_k = H^-1 g_k = L^-T D^-1 m_k"),
        r("dw", nv, "slot k: w_k - g_k'z_u"),
        r("lk", nn, "L of K_W, strict lower part"),
        r("dk", nv, "D of K_W"),
        r("dkinv", nv, ""),
        r("lam", nv, ""),
        r("lam_star", nv, ""),
        field(Elem::Int, "idx", &[nv], ""),
        field(Elem::Int, "nw", &[], ""),
        field(Elem::Bool, "in_w", &[nc], ""),
        r("kjj", nc, "row j: g_j'H^-1 g_j, while H and G stay"),
        field(Elem::Bool, "kjj_known", &[nc], ""),
        r("cm", nv, ""),
        r("cs", nv, ""),
        r("ck", nv, ""),
        r("cl", nv, ""),
        r("tv", nv, ""),
        r("z", nv, "current primal"),
        r("zr", nv, "last relaxed optimum"),
    ]
}

/// `<prefix>_state`: all mutable state of the controller.
pub fn state(d: Dims) -> Vec<Field> {
    let (nz, ny, nq, nv, nc) = (("NZ", d.nz), ("NY", d.ny), ("NQ", d.nq), ("NV", d.nv), ("NC", d.nc));
    let real = |name, dims: &[(&'static str, usize)], comment| field(Elem::Real, name, dims, comment);
    let mut f = vec![
        field(Elem::Bool, "initialised", &[], ""),
        real("prior", &[nz], "z_k|k-1"),
        real("posterior", &[nz], "z_k|k of the last good step"),
        real("last_input", &[], "model input over the last sample: u' [mil/s] (R-LPV) or u [mil]"),
        real("command_mil", &[], "command applied over the last sample [mil]"),
        real("last_pla_pct", &[], "PLA of the last sample [%]"),
        real("setpoint_mil", &[], "default clearance set point [mil]"),
        field(Elem::ActiveSet, "active", &[], ""),
        field(Elem::Workspace, "workspace", &[], ""),
        real("y_free", &[nq], "predicted free clearance [mil]"),
    ];
    if d.scheduled {
        f.push(field(Elem::Real, "theta", &[("NQ * M", d.nq * d.m)], "clearance response to the moves, built online"));
    }
    f.extend([
        real("hessian", &[("NV * NV", d.nv * d.nv)], ""),
        real("gradient", &[nv], ""),
        real("rows", &[("NC * NV", d.nc * d.nv)], ""),
        real("bounds", &[nc], ""),
        real("solution", &[nv], ""),
    ]);
    f.extend([
        real("last_good", &[ny], "input screening: last accepted value per channel"),
        real("last_raw", &[ny], "last raw value per channel"),
        field(Elem::Unsigned, "good_age", &[ny], "samples since the channel was last accepted"),
        field(Elem::Unsigned, "raw_run", &[ny], "consecutive bit-identical raw values"),
        field(Elem::Unsigned, "pla_age", &[], "samples since PLA was last accepted"),
        field(Elem::Unsigned, "bad_samples", &[], "consecutive samples with a rejected measurement or PLA"),
        field(Elem::Unsigned, "max_iterations", &[], "QP iteration cap in use"),
        field(Elem::Bool, "h_factored", &[], "the workspace holds the factor of the constant H"),
    ]);
    f
}

/// The fields as declarations for a prefix.
pub fn lines(fields: &[Field], prefix: &str) -> Vec<Line> {
    let upper = prefix.to_uppercase();
    fields
        .iter()
        .map(|f| {
            let ty = match f.elem {
                Elem::Real => format!("{prefix}_real"),
                Elem::QpReal => format!("{prefix}_qp_real"),
                Elem::Int => "int".into(),
                Elem::Unsigned => "unsigned int".into(),
                Elem::Bool => "bool".into(),
                Elem::ActiveSet => format!("{prefix}_qp_active_set"),
                Elem::Workspace => format!("{prefix}_qp_workspace"),
            };
            let dims: String = f.dims.iter().map(|(macro_, _)| format!("[{}]", prefixed(macro_, &upper))).collect();
            Line { decl: format!("{ty} {}{dims}", f.name), comment: f.comment }
        })
        .collect()
}

/// `NQ * M` → `TCC_NQ * TCC_M`.
fn prefixed(expr: &str, upper: &str) -> String {
    expr.split(" * ").map(|m| format!("{upper}_{m}")).collect::<Vec<_>>().join(" * ")
}

/// Size and alignment of a struct with natural alignment (int and unsigned 4
/// bytes, bool 1, real 4 or 8, as on x86-64 and ARM EABI): each field at the
/// next multiple of its alignment, the size rounded up to the largest.
pub fn layout(fields: &[Field], real: usize, d: Dims) -> (usize, usize) {
    let (mut offset, mut align) = (0usize, 1usize);
    for f in fields {
        let (size, a) = match f.elem {
            Elem::Real | Elem::QpReal => (real, real),
            Elem::Int | Elem::Unsigned => (4, 4),
            Elem::Bool => (1, 1),
            Elem::ActiveSet => layout(&active_set(d), real, d),
            Elem::Workspace => layout(&workspace(d), real, d),
        };
        let count: usize = f.dims.iter().map(|(_, n)| n).product();
        offset = offset.div_ceil(a) * a + size * count;
        align = align.max(a);
    }
    (offset.div_ceil(align) * align, align)
}

/// `sizeof(<prefix>_state)` in a precision (real = 4 or 8 bytes).
pub fn state_bytes(d: Dims, real: usize) -> usize {
    layout(&state(d), real, d).0
}
