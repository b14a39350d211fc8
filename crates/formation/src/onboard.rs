//! The per-fish coupling law and its integration step (`no_std`, heap-free).
//!
//! This is the code a robot runs (section 4.3): from its own phase and the
//! phases it received from its neighbours N_i it computes the phase
//! velocity of eqs. (4.2)-(4.3) with gain gamma,
//!
//! ```text
//! theta_i' = omega + gamma * sum_{j in N_i} sin(theta_i - theta_j),
//! ```
//!
//! through the identity sin(a - b) = sin a cos b - cos a sin b. The
//! simulators of [`crate::dynamics`] call [`velocity_from_sums`] too, so a
//! fish's phase velocity is bit-identical on board and in the simulator for
//! the same inputs (same neighbour order).

use crate::error::{FormationError, Result, finite, positive};
use crate::math::sincos;

/// Phase velocity from the fish's own `[sin, cos]` and the sums of its
/// neighbours' sines and cosines: `omega + gamma (s_i C_i - c_i S_i)`,
/// i.e. eq. (4.4) with gain gamma. The one formula of the crate.
#[inline(always)]
pub fn velocity_from_sums(
    omega: f64,
    gamma: f64,
    own: [f64; 2],
    sum_sin: f64,
    sum_cos: f64,
) -> f64 {
    omega + gamma * (own[0] * sum_cos - own[1] * sum_sin)
}

/// The antiphase law of eqs. (4.2)-(4.4): common frequency `omega` (rad/s)
/// and coupling gain `gamma > 0` (1/s; eq. 4.3 is `gamma = 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseLaw {
    omega: f64,
    gamma: f64,
}

impl PhaseLaw {
    /// A law with frequency `omega` (finite) and gain `gamma` (finite, > 0:
    /// a negative gain would be the in-phase Kuramoto model, not eq. 4.3).
    pub fn new(omega: f64, gamma: f64) -> Result<Self> {
        Ok(Self {
            omega: finite("omega", omega)?,
            gamma: positive("gamma", gamma)?,
        })
    }

    /// The common frequency omega (rad/s).
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// The coupling gain gamma (1/s).
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The control input `u_i = gamma * sum_j sin(theta_i - theta_j)` of
    /// eq. (4.3) from the fish's own phase and the received phases.
    /// Errors on a NaN or infinite phase.
    pub fn coupling(&self, own: f64, neighbours: &[f64]) -> Result<f64> {
        Ok(self.phase_velocity(own, neighbours)? - self.omega)
    }

    /// The phase velocity `omega + u_i` of eq. (4.2). Errors on a NaN or
    /// infinite phase (index 0 is `own`, then the neighbours).
    pub fn phase_velocity(&self, own: f64, neighbours: &[f64]) -> Result<f64> {
        check_phases(own, neighbours)?;
        let (s, c) = sincos(own);
        let (mut ss, mut sc) = (0.0, 0.0);
        for &p in neighbours {
            let (sj, cj) = sincos(p);
            ss += sj;
            sc += cj;
        }
        Ok(velocity_from_sums(self.omega, self.gamma, [s, c], ss, sc))
    }
}

fn check_phases(own: f64, neighbours: &[f64]) -> Result<()> {
    if !own.is_finite() {
        return Err(FormationError::NonFinitePhase { index: 0 });
    }
    if let Some(k) = neighbours.iter().position(|p| !p.is_finite()) {
        return Err(FormationError::NonFinitePhase { index: k + 1 });
    }
    Ok(())
}

/// One fish's phase oscillator with its integration step: the firmware's
/// state. Between two steps the neighbours' phases are known only through
/// their last estimates; during a step they are assumed to advance at
/// `neighbour_rate` (the nominal omega for dead reckoning, 0 to hold them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FishPhase {
    /// The fish's own phase theta_i (rad, unwrapped).
    pub theta: f64,
}

impl FishPhase {
    /// A fish starting at phase `theta` (finite).
    pub fn new(theta: f64) -> Result<Self> {
        if theta.is_finite() {
            Ok(Self { theta })
        } else {
            Err(FormationError::NonFinitePhase { index: 0 })
        }
    }

    /// Advances the phase by one classical RK4 step of length `dt > 0` under
    /// `law`, the neighbours' phases at the start of the step being
    /// `neighbours` and moving at `neighbour_rate` (rad/s) during it.
    /// Heap-free: the neighbours' sums at the stage times follow from one
    /// sine/cosine of `neighbour_rate * s` by the angle-addition formulas.
    /// Returns the phase velocity at the start of the step.
    pub fn step(
        &mut self,
        law: &PhaseLaw,
        dt: f64,
        neighbours: &[f64],
        neighbour_rate: f64,
    ) -> Result<f64> {
        positive("dt", dt)?;
        finite("neighbour_rate", neighbour_rate)?;
        check_phases(self.theta, neighbours)?;
        let (mut s0, mut c0) = (0.0, 0.0);
        for &p in neighbours {
            let (sj, cj) = sincos(p);
            s0 += sj;
            c0 += cj;
        }
        let sums = |tau: f64| -> (f64, f64) {
            if neighbour_rate == 0.0 {
                (s0, c0)
            } else {
                let (sr, cr) = sincos(neighbour_rate * tau);
                (s0 * cr + c0 * sr, c0 * cr - s0 * sr)
            }
        };
        let (om, ga) = (law.omega, law.gamma);
        let f = |theta: f64, sums: (f64, f64)| {
            let (s, c) = sincos(theta);
            velocity_from_sums(om, ga, [s, c], sums.0, sums.1)
        };
        let y = self.theta;
        let mid = sums(0.5 * dt);
        let k1 = f(y, (s0, c0));
        let k2 = f(y + 0.5 * dt * k1, mid);
        let k3 = f(y + 0.5 * dt * k2, mid);
        let k4 = f(y + dt * k3, sums(dt));
        self.theta = y + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        Ok(k1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::f64::consts::PI;

    #[test]
    fn law_values_and_errors() {
        let law = PhaseLaw::new(2.0, 1.5).unwrap();
        let v = law.phase_velocity(0.3, &[1.0, -0.4]).unwrap();
        let direct = 2.0 + 1.5 * (libm::sin(0.3 - 1.0) + libm::sin(0.3 + 0.4));
        assert!((v - direct).abs() < 1e-15);
        assert!((law.coupling(0.3, &[1.0, -0.4]).unwrap() - (direct - 2.0)).abs() < 1e-15);
        assert_eq!(law.phase_velocity(0.1, &[]).unwrap(), 2.0);
        assert!(matches!(
            law.phase_velocity(f64::NAN, &[]),
            Err(FormationError::NonFinitePhase { index: 0 })
        ));
        assert!(matches!(
            law.phase_velocity(0.0, &[0.0, f64::INFINITY]),
            Err(FormationError::NonFinitePhase { index: 2 })
        ));
        assert!(PhaseLaw::new(1.0, 0.0).is_err());
        assert!(PhaseLaw::new(1.0, -1.0).is_err());
        assert!(PhaseLaw::new(f64::NAN, 1.0).is_err());
    }

    #[test]
    fn two_fish_on_board_reach_antiphase() {
        // Two robots each running the firmware step, exchanging exact phases.
        let law = PhaseLaw::new(4.69, 1.5).unwrap();
        let (mut a, mut b) = (FishPhase::new(2.79).unwrap(), FishPhase::new(2.88).unwrap());
        let dt = 0.01;
        for _ in 0..2000 {
            let (pa, pb) = (a.theta, b.theta);
            a.step(&law, dt, &[pb], law.omega()).unwrap();
            b.step(&law, dt, &[pa], law.omega()).unwrap();
        }
        assert!(crate::math::antiphase_error(a.theta - b.theta) < 1e-9);
        // The closed form: d = theta_a - theta_b obeys d' = 2 gamma sin d.
        // tan(d/2) = tan(d0/2) exp(2 gamma t) (checked against the RK4 run).
        let d0: f64 = 2.79 - 2.88;
        let t = 0.5;
        let exact = 2.0 * libm::atan(libm::tan(d0 / 2.0) * libm::exp(2.0 * 1.5 * t));
        let (mut a, mut b) = (FishPhase::new(2.79).unwrap(), FishPhase::new(2.88).unwrap());
        for _ in 0..500 {
            let (pa, pb) = (a.theta, b.theta);
            a.step(&law, 0.001, &[pb], law.omega()).unwrap();
            b.step(&law, 0.001, &[pa], law.omega()).unwrap();
        }
        // Each robot extrapolates its neighbour at omega during a step, not at
        // omega + u_j: a first-order (O(dt)) splitting error, 4e-4 here.
        let e = ((a.theta - b.theta) - exact).abs();
        assert!(e < 1e-3 && e > 1e-6, "{} vs {exact}", a.theta - b.theta);
        assert!(exact.abs() < PI);
    }

    #[test]
    fn step_rejects_bad_input() {
        let law = PhaseLaw::new(0.0, 1.0).unwrap();
        let mut f = FishPhase::new(0.0).unwrap();
        assert!(f.step(&law, 0.0, &[1.0], 0.0).is_err());
        assert!(f.step(&law, 0.1, &[f64::NAN], 0.0).is_err());
        assert!(f.step(&law, 0.1, &[1.0], f64::NAN).is_err());
        assert!(FishPhase::new(f64::INFINITY).is_err());
    }
}
