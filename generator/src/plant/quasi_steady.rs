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
    model: Box<dyn DesignModel + 'a>,
    /// Indices into the full state of the kept and of the residualised states.
    slow: Vec<usize>,
    fast: Vec<usize>,
    last: RefCell<Option<Solved>>,
    error: RefCell<Option<TrimError>>,
}

impl<'a> QuasiSteady<'a> {
    /// Residualise the states `names` of `model`.
    pub fn new(model: Box<dyn DesignModel + 'a>, names: &[String]) -> Result<Self, QuasiSteadyError> {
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

    /// The wrapped model's failure, else a quasi-steady solve's.
    fn failure(&self) -> Option<String> {
        let own = self.take_error().map(|e| format!("quasi-steady states: {e}"));
        self.model.failure().or(own)
    }
}
