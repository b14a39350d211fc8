//! The adaptive Dormand-Prince 5(4) pair on the phase model (eq. 4.4)
//! with error control (Hairer-Norsett-Wanner step-size rule, FSAL).

use alloc::vec;
use alloc::vec::Vec;
use core::sync::atomic::{AtomicBool, Ordering};

use super::kernel::*;
use super::{Parallelism, PhaseModel};
use crate::error::{FormationError, Result, positive};

/// Options of the adaptive Dormand-Prince integrator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DopriOptions {
    /// Relative tolerance (> 0).
    pub rtol: f64,
    /// Absolute tolerance (> 0).
    pub atol: f64,
    /// First trial step (> 0).
    pub h_init: f64,
    /// Largest step (> 0).
    pub h_max: f64,
    /// Give up below this step (> 0).
    pub h_min: f64,
}

impl Default for DopriOptions {
    fn default() -> Self {
        Self {
            rtol: 1e-9,
            atol: 1e-9,
            h_init: 1e-2,
            h_max: 1.0,
            h_min: 1e-12,
        }
    }
}

impl DopriOptions {
    pub(super) fn check(&self) -> Result<()> {
        positive("rtol", self.rtol)?;
        positive("atol", self.atol)?;
        positive("h_init", self.h_init)?;
        positive("h_max", self.h_max)?;
        positive("h_min", self.h_min)?;
        Ok(())
    }
}

/// Counters of an adaptive run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DopriStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
}

// Dormand-Prince 5(4) tableau.
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const B1: f64 = 35.0 / 384.0;
const B3: f64 = 500.0 / 1113.0;
const B4: f64 = 125.0 / 192.0;
const B5: f64 = -2187.0 / 6784.0;
const B6: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;

/// Adaptive Dormand-Prince 5(4) with error control for eq. (4.4). The
/// error norm is the RMS of `err_i / (atol + rtol max(|y_i|, |y_new_i|))`;
/// steps are accepted when it is <= 1. Workspace preallocated (9 n values).
#[derive(Debug, Clone)]
pub struct DormandPrince {
    k: [Vec<f64>; 7],
    x: Vec<f64>,
    tables: Tables,
    opts: DopriOptions,
    h: f64,
    fsal: bool,
    par: Parallelism,
    stats: DopriStats,
}

impl DormandPrince {
    /// A workspace for `n` oscillators.
    pub fn new(n: usize, opts: DopriOptions, par: Parallelism) -> Result<Self> {
        opts.check()?;
        Ok(Self {
            k: core::array::from_fn(|_| vec![0.0; n]),
            x: vec![0.0; n],
            tables: Tables::new(n),
            opts,
            h: opts.h_init.min(opts.h_max),
            fsal: false,
            par,
            stats: DopriStats::default(),
        })
    }

    /// Counters so far.
    pub fn stats(&self) -> DopriStats {
        self.stats
    }

    /// The next trial step size.
    pub fn step_size(&self) -> f64 {
        self.h
    }

    pub(super) fn eval(&mut self, model: &PhaseModel, which: usize) {
        sincos_pass(&self.x, &mut self.tables, self.par);
        derivative_pass(model, &self.tables, &mut self.k[which], self.par);
    }

    /// Integrates `theta` from `*t` to `t_end` (> `*t`), updating both.
    /// Reuses the last step size and the FSAL derivative when called
    /// repeatedly on the same trajectory (call [`DormandPrince::reset`]
    /// after changing `theta` by other means).
    pub fn advance(
        &mut self,
        model: &PhaseModel,
        theta: &mut [f64],
        t: &mut f64,
        t_end: f64,
    ) -> Result<()> {
        let never = AtomicBool::new(false);
        self.advance_cancellable(model, theta, t, t_end, &never)
            .map(|_| ())
    }

    /// [`DormandPrince::advance`] with a cancellation hook: returns
    /// `Ok(false)` (with `theta` and `t` at the last accepted step) as soon
    /// as `cancel` is set, checked before every step; `Ok(true)` when done.
    pub fn advance_cancellable(
        &mut self,
        model: &PhaseModel,
        theta: &mut [f64],
        t: &mut f64,
        t_end: f64,
        cancel: &AtomicBool,
    ) -> Result<bool> {
        let n = model.len();
        if theta.len() != n || self.x.len() != n {
            return Err(FormationError::SizeMismatch {
                expected: n,
                got: theta.len(),
            });
        }
        if !t_end.is_finite() || !t.is_finite() {
            return Err(FormationError::Parameter {
                name: "t_end",
                reason: "must be finite",
            });
        }
        if !self.fsal {
            self.x.copy_from_slice(theta);
            self.eval(model, 0);
            self.fsal = true;
        }
        while *t < t_end {
            if cancel.load(Ordering::Relaxed) {
                return Ok(false);
            }
            let last = t_end - *t <= self.h * (1.0 + 1e-12);
            let h = if last { t_end - *t } else { self.h };
            let err = self.try_step(model, theta, h);
            if !err.is_finite() {
                return Err(FormationError::NonFinitePhase { index: 0 });
            }
            if err <= 1.0 {
                self.stats.accepted += 1;
                *t = if last { t_end } else { *t + h };
                theta.copy_from_slice(&self.x);
                self.k.swap(0, 6);
                let fac = if err == 0.0 {
                    5.0
                } else {
                    (0.9 * libm::pow(err, -0.2)).clamp(0.2, 5.0)
                };
                if !last || fac < 1.0 {
                    self.h = (h * fac).min(self.opts.h_max);
                }
            } else {
                self.stats.rejected += 1;
                self.h = h * (0.9 * libm::pow(err, -0.2)).clamp(0.2, 1.0);
                if self.h < self.opts.h_min {
                    return Err(FormationError::StepSizeUnderflow { t: *t });
                }
            }
        }
        Ok(true)
    }

    /// Forgets the FSAL derivative (after `theta` was changed externally).
    pub fn reset(&mut self) {
        self.fsal = false;
    }

    /// One trial step from `theta` with the FSAL k1; leaves the 5th-order
    /// solution in `x`, its derivative in k7, and returns the error norm.
    pub(super) fn try_step(&mut self, model: &PhaseModel, y: &[f64], h: f64) -> f64 {
        let n = y.len();
        macro_rules! combo {
            ($($c:expr => $k:expr),+) => {{
                for i in 0..n {
                    self.x[i] = y[i] + h * (0.0 $(+ $c * self.k[$k][i])+);
                }
            }};
        }
        combo!(A21 => 0);
        self.eval(model, 1);
        combo!(A31 => 0, A32 => 1);
        self.eval(model, 2);
        combo!(A41 => 0, A42 => 1, A43 => 2);
        self.eval(model, 3);
        combo!(A51 => 0, A52 => 1, A53 => 2, A54 => 3);
        self.eval(model, 4);
        combo!(A61 => 0, A62 => 1, A63 => 2, A64 => 3, A65 => 4);
        self.eval(model, 5);
        combo!(B1 => 0, B3 => 2, B4 => 3, B5 => 4, B6 => 5);
        self.eval(model, 6);
        let (rtol, atol) = (self.opts.rtol, self.opts.atol);
        let mut sum = 0.0;
        for (i, (&yi, &xi)) in y.iter().zip(&self.x).enumerate() {
            let k = &self.k;
            let e = h
                * (E1 * k[0][i]
                    + E3 * k[2][i]
                    + E4 * k[3][i]
                    + E5 * k[4][i]
                    + E6 * k[5][i]
                    + E7 * k[6][i]);
            let sc = atol + rtol * yi.abs().max(xi.abs());
            sum += (e / sc) * (e / sc);
        }
        libm::sqrt(sum / n as f64)
    }
}
