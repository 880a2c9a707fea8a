//! Design-model reduction by name: the named states are taken as
//! quasi-steady (residualised, the singular-perturbation reduction). The
//! reduced model keeps the other ("slow") states x_s; at a reduced state its
//! derivatives and outputs are those of the full model at (x_s, x_f), where
//! the named ("fast") states x_f solve f_f(x_s, x_f, u, v) = 0 by Newton's
//! method (`trim`'s shared Newton, on f_f scaled by the fast states' scales).
//!
//! Each solve starts from the last solution (cached), else from the full
//! model's equilibrium at the lever position. A solve that fails from both
//! makes that evaluation's values NaN (so a trim stops as not converged),
//! like `FmuDesignModel`, and keeps the first error for
//! [`QuasiSteady::take_error`].
//!
//! Linearised, the reduction is A_r = A_ss − A_sf A_ff⁻¹ A_fs (and B_r, C_r,
//! D_r alike); it keeps the steady-state gains exactly, and the slow modes
//! to O(ε), ε the ratio of the slow to the fast time constants.

use crate::plant::trim::{self, TrimError};
use crate::plant::{DesignModel, Equilibrium};
use std::cell::RefCell;

/// Why a reduction cannot be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum QuasiSteadyError {
    #[error("quasi-steady state `{name}` is not a state of the design model, whose states are: {}", states.join(", "))]
    NotAState { name: String, states: Vec<String> },
    #[error("quasi-steady state `{name}` is named twice")]
    NamedTwice { name: String },
    #[error("every state of the design model ({}) is named quasi-steady; at least one must stay dynamic", states.join(", "))]
    EveryState { states: Vec<String> },
}

/// The last solve: the point it was for and the full state it found.
struct Solved {
    slow: Vec<f64>,
    uact_mil: f64,
    pla_pct: f64,
    full: Vec<f64>,
}

/// A design model with the named states residualised.
pub struct QuasiSteady<'a> {
    model: &'a dyn DesignModel,
    /// Indices into the full state of the kept and of the residualised states.
    slow: Vec<usize>,
    fast: Vec<usize>,
    last: RefCell<Option<Solved>>,
    error: RefCell<Option<TrimError>>,
}

impl<'a> QuasiSteady<'a> {
    /// Residualise the states `names` of `model`.
    pub fn new(model: &'a dyn DesignModel, names: &[String]) -> Result<Self, QuasiSteadyError> {
        let states = model.state_names();
        let mut fast = Vec::with_capacity(names.len());
        for name in names {
            let Some(k) = states.iter().position(|s| s == name) else {
                return Err(QuasiSteadyError::NotAState { name: name.clone(), states });
            };
            if fast.contains(&k) {
                return Err(QuasiSteadyError::NamedTwice { name: name.clone() });
            }
            fast.push(k);
        }
        let slow: Vec<usize> = (0..states.len()).filter(|k| !fast.contains(k)).collect();
        if slow.is_empty() {
            return Err(QuasiSteadyError::EveryState { states });
        }
        Ok(QuasiSteady { model, slow, fast, last: RefCell::new(None), error: RefCell::new(None) })
    }

    /// The first failed quasi-steady solve, if any (and clear it).
    pub fn take_error(&self) -> Option<TrimError> {
        self.error.borrow_mut().take()
    }

    fn pick<T: Clone>(v: &[T], idx: &[usize]) -> Vec<T> {
        idx.iter().map(|&k| v[k].clone()).collect()
    }

    /// `base` with the kept states set to `slow`.
    fn embed(&self, slow: &[f64], base: &[f64]) -> Vec<f64> {
        let mut full = base.to_vec();
        for (x, &k) in slow.iter().zip(&self.slow) {
            full[k] = *x;
        }
        full
    }

    /// The full state at a reduced one: the last one again if it is for the same point, else solved
    /// from the last solution, else from the full model's equilibrium at `pla_pct`.
    fn full_state(&self, slow: &[f64], uact_mil: f64, pla_pct: f64) -> Result<Vec<f64>, TrimError> {
        let warm = match self.last.borrow().as_ref() {
            Some(s) if s.slow == slow && s.uact_mil == uact_mil && s.pla_pct == pla_pct => return Ok(s.full.clone()),
            s => s.map(|s| s.full.clone()),
        };
        let full = match warm.map(|w| self.solve(self.embed(slow, &w), uact_mil, pla_pct)) {
            Some(Ok(full)) => full,
            _ => {
                let eq = self.model.equilibrium(pla_pct, uact_mil)?;
                self.solve(self.embed(slow, &eq.state), uact_mil, pla_pct)?
            }
        };
        *self.last.borrow_mut() = Some(Solved { slow: slow.to_vec(), uact_mil, pla_pct, full: full.clone() });
        Ok(full)
    }

    /// Newton on the fast states of `full`, the kept ones held.
    fn solve(&self, mut full: Vec<f64>, uact_mil: f64, pla_pct: f64) -> Result<Vec<f64>, TrimError> {
        let scales = Self::pick(&self.model.state_scales(), &self.fast);
        let with_fast = |full: &mut [f64], z: &[f64]| {
            for (v, &k) in z.iter().zip(&self.fast) {
                full[k] = *v;
            }
        };
        let residual_of = |z: &[f64]| -> Vec<f64> {
            let mut x = full.clone();
            with_fast(&mut x, z);
            let f = self.model.derivatives(&x, uact_mil, pla_pct);
            self.fast.iter().zip(&scales).map(|(&k, s)| f[k] / s).collect()
        };
        let (z, _, _) = trim::newton(pla_pct, &Self::pick(&full, &self.fast), &scales, &residual_of)?;
        with_fast(&mut full, &z);
        Ok(full)
    }

    /// The full state at a reduced one, or the reduced one with NaN fast states when they have no
    /// solution (the error kept).
    fn full_or_nan(&self, slow: &[f64], uact_mil: f64, pla_pct: f64) -> (Vec<f64>, bool) {
        match self.full_state(slow, uact_mil, pla_pct) {
            Ok(full) => (full, true),
            Err(e) => {
                self.error.borrow_mut().get_or_insert(e);
                (self.embed(slow, &vec![f64::NAN; self.slow.len() + self.fast.len()]), false)
            }
        }
    }
}

impl DesignModel for QuasiSteady<'_> {
    fn state_names(&self) -> Vec<String> {
        Self::pick(&self.model.state_names(), &self.slow)
    }

    fn state_scales(&self) -> Vec<f64> {
        Self::pick(&self.model.state_scales(), &self.slow)
    }

    fn derivatives(&self, x: &[f64], uact_mil: f64, pla_pct: f64) -> Vec<f64> {
        let (full, ok) = self.full_or_nan(x, uact_mil, pla_pct);
        let f = Self::pick(&self.model.derivatives(&full, uact_mil, pla_pct), &self.slow);
        if ok { f } else { vec![f64::NAN; f.len()] }
    }

    fn outputs(&self, x: &[f64], uact_mil: f64, pla_pct: f64) -> Vec<f64> {
        let (full, ok) = self.full_or_nan(x, uact_mil, pla_pct);
        let y = self.model.outputs(&full, uact_mil, pla_pct);
        if ok { y } else { vec![f64::NAN; y.len()] }
    }

    /// The full model's equilibrium restricted to the kept states (it is one
    /// of the reduced model: its fast states solve f_f = 0); it also seeds the
    /// next solve.
    fn equilibrium(&self, pla_pct: f64, uact_mil: f64) -> Result<Equilibrium, TrimError> {
        let eq = self.model.equilibrium(pla_pct, uact_mil)?;
        let slow = Self::pick(&eq.state, &self.slow);
        *self.last.borrow_mut() = Some(Solved { slow: slow.clone(), uact_mil, pla_pct, full: eq.state });
        Ok(Equilibrium { state: slow, residual: eq.residual })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::time_constants::state_modes;
    use crate::design::linearize::linearize;
    use crate::engine::ActuatorKind;
    use crate::engine::core::Degradation;
    use crate::engine::modelled::ModelledEngine;
    use nalgebra::{DMatrix, DVector};

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// dx/dt = A x + B1 u + B2 v, y = C x + D1 u + D2 v.
    struct Linear {
        a: DMatrix<f64>,
        b1: DVector<f64>,
        b2: DVector<f64>,
        c: DMatrix<f64>,
        d1: DVector<f64>,
        d2: DVector<f64>,
    }

    impl DesignModel for Linear {
        fn state_names(&self) -> Vec<String> {
            (0..self.a.nrows()).map(|k| format!("x{k}")).collect()
        }
        fn state_scales(&self) -> Vec<f64> {
            vec![1.0; self.a.nrows()]
        }
        fn derivatives(&self, x: &[f64], u: f64, v: f64) -> Vec<f64> {
            (&self.a * DVector::from_column_slice(x) + &self.b1 * u + &self.b2 * v).as_slice().to_vec()
        }
        fn outputs(&self, x: &[f64], u: f64, v: f64) -> Vec<f64> {
            (&self.c * DVector::from_column_slice(x) + &self.d1 * u + &self.d2 * v).as_slice().to_vec()
        }
        fn equilibrium(&self, v: f64, u: f64) -> Result<Equilibrium, TrimError> {
            let x = self.a.clone().lu().solve(&-(&self.b1 * u + &self.b2 * v)).unwrap();
            Ok(Equilibrium { state: x.as_slice().to_vec(), residual: 0.0 })
        }
    }

    #[test]
    fn a_linear_two_time_scale_system_linearises_to_the_analytic_reduced_model() {
        // states x0..x3, x1 and x3 fast (eigenvalues of their block near −50 and −80), coupled both ways
        #[rustfmt::skip]
        let a = DMatrix::from_row_slice(4, 4, &[
            -1.0,   0.5,  0.2,   0.3,
             4.0, -50.0,  1.0,   6.0,
             0.1,  -0.4, -0.5,   0.2,
            -3.0,   2.0,  5.0, -80.0,
        ]);
        let m = Linear {
            a,
            b1: DVector::from_column_slice(&[0.3, 20.0, -0.1, 5.0]),
            b2: DVector::from_column_slice(&[0.0, -2.0, 0.4, 1.0]),
            c: DMatrix::from_row_slice(2, 4, &[1.0, 0.5, 0.0, -0.2, 0.0, 1.0, 2.0, 3.0]),
            d1: DVector::from_column_slice(&[0.1, 0.0]),
            d2: DVector::from_column_slice(&[0.0, -0.3]),
        };
        let (s, f) = ([0, 2], [1, 3]);
        let block =
            |m: &DMatrix<f64>, r: &[usize], c: &[usize]| DMatrix::from_fn(r.len(), c.len(), |i, j| m[(r[i], c[j])]);
        let col = |v: &DVector<f64>| DMatrix::from_column_slice(v.len(), 1, v.as_slice());
        let a22_inv = block(&m.a, &f, &f).try_inverse().unwrap();
        let (a12, a21) = (block(&m.a, &s, &f), block(&m.a, &f, &s));
        let c2 = block(&m.c, &[0, 1], &f);
        let want = [
            block(&m.a, &s, &s) - &a12 * &a22_inv * &a21,
            block(&col(&m.b1), &s, &[0]) - &a12 * &a22_inv * block(&col(&m.b1), &f, &[0]),
            block(&col(&m.b2), &s, &[0]) - &a12 * &a22_inv * block(&col(&m.b2), &f, &[0]),
            block(&m.c, &[0, 1], &s) - &c2 * &a22_inv * &a21,
            col(&m.d1) - &c2 * &a22_inv * block(&col(&m.b1), &f, &[0]),
            col(&m.d2) - &c2 * &a22_inv * block(&col(&m.b2), &f, &[0]),
        ];
        let qs = QuasiSteady::new(&m, &names(&["x1", "x3"])).unwrap();
        assert_eq!(qs.state_names(), names(&["x0", "x2"]));
        let (pla, u0) = (30.0, 50.0);
        let eq = qs.equilibrium(pla, u0).unwrap();
        let lp = linearize(&qs, &eq, pla, u0);
        let got = [&lp.a, &lp.b1, &lp.b2, &lp.c, &lp.d1, &lp.d2];
        for (k, (g, w)) in got.iter().zip(&want).enumerate() {
            assert!((*g - w).amax() <= 1e-7, "matrix {k}: {g} vs {w}");
        }
        assert!(qs.take_error().is_none());
    }

    /// dz/dt = (g(x) − z)/ε with g(x) = sin x1 + x2², z first; dx1/dt = −x1 + 0.5 z, dx2/dt = −0.5 x2 + u/100 − 0.1 z.
    struct TwoScale {
        eps: f64,
    }

    fn g(x1: f64, x2: f64) -> f64 {
        x1.sin() + x2 * x2
    }

    fn slow_derivatives(x1: f64, x2: f64, z: f64, u: f64) -> [f64; 2] {
        [-x1 + 0.5 * z, -0.5 * x2 + u / 100.0 - 0.1 * z]
    }

    impl DesignModel for TwoScale {
        fn state_names(&self) -> Vec<String> {
            names(&["z", "x1", "x2"])
        }
        fn state_scales(&self) -> Vec<f64> {
            vec![1.0; 3]
        }
        fn derivatives(&self, x: &[f64], u: f64, _v: f64) -> Vec<f64> {
            let [d1, d2] = slow_derivatives(x[1], x[2], x[0], u);
            vec![(g(x[1], x[2]) - x[0]) / self.eps, d1, d2]
        }
        fn outputs(&self, x: &[f64], _u: f64, _v: f64) -> Vec<f64> {
            vec![x[0], x[1] * x[2]]
        }
        fn equilibrium(&self, v: f64, u: f64) -> Result<Equilibrium, TrimError> {
            trim::equilibrium_newton(self, v, u, &[0.5, 0.2, 0.3])
        }
    }

    #[test]
    fn a_nonlinear_fast_state_is_replaced_by_its_closed_form_quasi_steady_value() {
        let m = TwoScale { eps: 1e-3 };
        let qs = QuasiSteady::new(&m, &names(&["z"])).unwrap();
        // a walk through the state space, each point warm-started from the one before
        for (x1, x2, u) in [(0.2, 0.3, 40.0), (1.5, -0.7, 60.0), (-2.0, 1.2, 10.0), (3.0, 0.0, 90.0), (0.2, 0.3, 40.0)]
        {
            let z = g(x1, x2);
            let got = qs.derivatives(&[x1, x2], u, 50.0);
            for (gv, w) in got.iter().zip(slow_derivatives(x1, x2, z, u)) {
                assert!((gv - w).abs() <= 1e-10 * (1.0 + w.abs()), "at ({x1}, {x2}): {got:?} vs z = {z}");
            }
            let y = qs.outputs(&[x1, x2], u, 50.0);
            assert!((y[0] - z).abs() <= 1e-10 * (1.0 + z.abs()) && y[1] == x1 * x2, "at ({x1}, {x2}): {y:?}");
        }
        // the equilibrium is the full one without z, and an equilibrium of the reduced model
        let full = m.equilibrium(50.0, 40.0).unwrap();
        let eq = qs.equilibrium(50.0, 40.0).unwrap();
        assert_eq!(eq.state, full.state[1..]);
        assert!(qs.derivatives(&eq.state, 40.0, 50.0).iter().all(|d| d.abs() <= 1e-9));
        assert!(qs.take_error().is_none());
    }

    /// dz/dt = x1 − z², dx1/dt = −x1 + u: no quasi-steady z while x1 < 0.
    struct NoRoot;

    impl DesignModel for NoRoot {
        fn state_names(&self) -> Vec<String> {
            names(&["x1", "z"])
        }
        fn state_scales(&self) -> Vec<f64> {
            vec![1.0; 2]
        }
        fn derivatives(&self, x: &[f64], u: f64, _v: f64) -> Vec<f64> {
            vec![-x[0] + u, x[0] - x[1] * x[1]]
        }
        fn outputs(&self, x: &[f64], _u: f64, _v: f64) -> Vec<f64> {
            vec![x[1], x[0], 1.0]
        }
        fn equilibrium(&self, _v: f64, u: f64) -> Result<Equilibrium, TrimError> {
            Ok(Equilibrium { state: vec![u, u.abs().sqrt()], residual: 0.0 })
        }
    }

    #[test]
    fn a_fast_state_without_a_solution_gives_nan_values_and_keeps_the_error_then_recovers() {
        let qs = QuasiSteady::new(&NoRoot, &names(&["z"])).unwrap();
        assert!(qs.derivatives(&[4.0], 1.0, 0.0)[0] == -3.0 && qs.take_error().is_none());
        let (d, y) = (qs.derivatives(&[-1.0], 1.0, 0.0), qs.outputs(&[-1.0], 1.0, 0.0));
        assert!(d.len() == 1 && d[0].is_nan(), "{d:?}");
        assert!(y.len() == 3 && y.iter().all(|v| v.is_nan()), "{y:?}");
        let e = qs.take_error().expect("the failed solve is kept");
        assert!(matches!(e, TrimError::NoConvergence { .. } | TrimError::Singular { .. }), "{e}");
        assert!(qs.take_error().is_none(), "taken once");
        let y = qs.outputs(&[9.0], 1.0, 0.0);
        assert!((y[0] - 3.0).abs() <= 1e-12, "{y:?}");
    }

    #[test]
    fn bad_names_are_refused_saying_which_states_exist() {
        let m = TwoScale { eps: 1e-3 };
        let err = QuasiSteady::new(&m, &names(&["x1", "y"])).err().unwrap();
        assert_eq!(err, QuasiSteadyError::NotAState { name: "y".into(), states: names(&["z", "x1", "x2"]) });
        assert!(err.to_string().contains("`y`") && err.to_string().contains("z, x1, x2"), "{err}");
        let err = QuasiSteady::new(&m, &names(&["z", "x2", "z"])).err().unwrap();
        assert_eq!(err, QuasiSteadyError::NamedTwice { name: "z".into() });
        let err = QuasiSteady::new(&m, &names(&["x2", "z", "x1"])).err().unwrap();
        assert_eq!(err, QuasiSteadyError::EveryState { states: names(&["z", "x1", "x2"]) });
        assert!(QuasiSteady::new(&m, &[]).unwrap().state_names() == m.state_names());
    }

    fn sorted_eigenvalues(a: &DMatrix<f64>) -> Vec<nalgebra::Complex<f64>> {
        let mut l: Vec<_> = a.clone().complex_eigenvalues().iter().copied().collect();
        l.sort_by(|p, q| p.re.total_cmp(&q.re).then(p.im.total_cmp(&q.im)));
        l
    }

    /// Steady-state gain D − C A⁻¹ B of a linear point, from u and from v.
    fn dc_gain(lp: &crate::design::linearize::LinearPoint) -> DMatrix<f64> {
        let inv = lp.a.clone().try_inverse().unwrap();
        let mut g = DMatrix::zeros(lp.c.nrows(), 2);
        g.set_column(0, &(&lp.d1 - &lp.c * &inv * &lp.b1).column(0));
        g.set_column(1, &(&lp.d2 - &lp.c * &inv * &lp.b2).column(0));
        g
    }

    /// The relative distance from `l` to the nearest of `to`.
    fn nearest(l: nalgebra::Complex<f64>, to: &[nalgebra::Complex<f64>]) -> f64 {
        to.iter().map(|t| (t - l).norm()).fold(f64::INFINITY, f64::min) / l.norm()
    }

    #[test]
    fn on_the_hydraulic_engine_residualising_a_fast_state_keeps_the_slow_modes_and_the_steady_state_gains() {
        let m = ModelledEngine { actuator: ActuatorKind::Hydraulic, degradation: Degradation::NOMINAL };
        let full_names = DesignModel::state_names(&m);
        // xact_mil: the actuator's fastest lag (τ = 1/223.2 s); the cascade feeds nothing back, so the
        // reduction is exact. comp_roll_off: the fastest core state (τ ≈ 0.03 s), coupled both ways with
        // the spools and the fuel loop, so the slow modes move by O(ε), ε = |λ_slow / λ_fast|.
        for (fast, exact) in [("xact_mil", true), ("comp_roll_off", false)] {
            let qs = QuasiSteady::new(&m, &names(&[fast])).unwrap();
            for pla in [0.0, 50.0, 100.0] {
                let full = linearize(&m, &DesignModel::equilibrium(&m, pla, 50.0).unwrap(), pla, 50.0);
                let red = linearize(&qs, &qs.equilibrium(pla, 50.0).unwrap(), pla, 50.0);
                assert!(qs.take_error().is_none(), "{fast} PLA {pla}");
                assert_eq!(red.a.nrows(), full.a.nrows() - 1);
                // residualisation keeps the steady-state gains exactly
                let (gf, gr) = (dc_gain(&full), dc_gain(&red));
                assert!((&gf - &gr).amax() <= 1e-9 * gf.amax(), "{fast} PLA {pla}: {gr} vs {gf}");
                let (lf, lr) = (sorted_eigenvalues(&full.a), sorted_eigenvalues(&red.a));
                // the residualised state's own mode, as the time-constant report finds it
                let mf = state_modes(&full.a);
                let lambda_fast = 1.0 / mf[full_names.iter().position(|n| n == fast).unwrap()].tau_s;
                for l in &lr {
                    let eps = l.norm() / lambda_fast;
                    let err = nearest(*l, &lf);
                    if exact {
                        assert!(err <= 1e-9, "{fast} PLA {pla}: {l} is {err:e} from the full model's modes");
                    } else if eps <= 0.01 {
                        // singular perturbation guarantees O(ε); this loop shows ~0.25 ε²
                        assert!(err <= eps * eps, "{fast} PLA {pla}: {l} (ε {eps:e}) is {err:e} from the full modes");
                    }
                }
                if exact {
                    // the time-constant report on the reduced model: each kept state its full-model τ
                    for (name, r) in qs.state_names().iter().zip(&state_modes(&red.a)) {
                        let f = &mf[full_names.iter().position(|n| n == name).unwrap()];
                        assert!((r.tau_s - f.tau_s).abs() <= 1e-9 * f.tau_s, "PLA {pla} {name}: {r:?} vs {f:?}");
                    }
                }
            }
        }
    }
}
