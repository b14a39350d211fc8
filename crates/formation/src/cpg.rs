//! Coupled CPGs: eq. (4.9) of section 4.3 (`std`).
//!
//! Each fish i is a 3-joint CPG of chapter 3 (shoal-cpg's exact stepper).
//! The fish are coupled through the first joint only: the desired phase
//! velocity of joint 1 of fish i is raised from omega to
//!
//! ```text
//! omega + gamma * sum_{j in N_i} sin(phi_i1 - phi_j1),
//! ```
//!
//! which is the bracket `-2 (phi_i1' - omega - gamma sum sin(...))` of eq.
//! (4.9) (the thesis's "coupling -gamma sum sin(phi_i1 - phi_j1)" is that
//! term inside the bracket). It has the sign of eq. (4.4), which drives
//! neighbours to antiphase; the opposite sign synchronizes them in phase
//! (test `fig46_sign_of_the_coupling`). The correction is computed from
//! the phases at the start of each step and held over the step.

use alloc::vec::Vec;

use shoal_cpg::{Command, Cpg, CpgState, Gains, LinearCpg};

use crate::error::{FormationError, Result, finite, positive};
use crate::graph::Graph;
use crate::math::sincos;

/// Parameters of the coupled CPGs (section 4.3).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoupledCpgParams {
    /// Body-wave frequency omega (rad/s), the same for every joint.
    pub omega: f64,
    /// Amplitudes R_1..R_3 (rad).
    pub amplitudes: [f64; 3],
    /// Biases varphi_12, varphi_13 (rad): desired phi_2 - phi_1, phi_3 - phi_1.
    pub biases: [f64; 2],
    /// alpha = beta (1/s), amplitude and offset gains.
    pub alpha: f64,
    /// mu (1/s), phase gain.
    pub mu: f64,
    /// Inter-fish coupling gain gamma (1/s, > 0).
    pub gamma: f64,
    /// Time at which the coupling is switched on (s).
    pub t_on: f64,
    /// +1: the antiphase law of eq. (4.4); -1: the opposite sign (in phase),
    /// for comparison only.
    pub sign: f64,
}

impl CoupledCpgParams {
    /// The values of section 4.3 / Fig. 4.6: omega = 4.69 rad/s,
    /// R = (0.26, 0.44, 0.52), biases (-1.33, -1.85), alpha = beta =
    /// 8.72/s, mu = 4.36/s, gamma = 1.5/s, controllers on at t = 2 s.
    pub fn fig46() -> Self {
        Self {
            omega: 4.69,
            amplitudes: [0.26, 0.44, 0.52],
            biases: [-1.33, -1.85],
            alpha: 8.72,
            mu: 4.36,
            gamma: 1.5,
            t_on: 2.0,
            sign: 1.0,
        }
    }
}

/// Recorded run: for sample k, fish i, joint m: `phases[(k * n + i) * 3 + m]`
/// (unwrapped) and the joint angles `angles[...]` (eq. 4.9, y_im).
#[derive(Debug, Clone, PartialEq)]
pub struct CoupledRun {
    /// Number of fish.
    pub n: usize,
    /// Sample times.
    pub times: Vec<f64>,
    /// Phases phi_im.
    pub phases: Vec<f64>,
    /// Outputs y_im = x_im + r_im cos phi_im.
    pub angles: Vec<f64>,
}

impl CoupledRun {
    /// phi_im at sample k.
    pub fn phase(&self, k: usize, i: usize, m: usize) -> f64 {
        self.phases[(k * self.n + i) * 3 + m]
    }
}

/// Simulates n coupled 3-joint CPGs on the neighbour graph `graph` for
/// `t_end` seconds with steps of `dt`, recording every `sample` seconds.
/// Every fish starts swimming steadily (r = R, x = 0, joints locked at
/// their biases, phase velocities omega) with first-joint phase
/// `first_phases[i]`.
pub fn simulate_coupled_cpgs(
    graph: &Graph,
    p: &CoupledCpgParams,
    first_phases: &[f64],
    t_end: f64,
    dt: f64,
    sample: f64,
) -> Result<CoupledRun> {
    let n = graph.len();
    if first_phases.len() != n {
        return Err(FormationError::SizeMismatch {
            expected: n,
            got: first_phases.len(),
        });
    }
    if let Some(index) = first_phases.iter().position(|x| !x.is_finite()) {
        return Err(FormationError::NonFinitePhase { index });
    }
    positive("omega", p.omega)?;
    positive("gamma", p.gamma)?;
    positive("t_end", t_end)?;
    positive("dt", dt)?;
    positive("sample", sample)?;
    finite("t_on", p.t_on)?;
    if p.sign != 1.0 && p.sign != -1.0 {
        return Err(FormationError::Parameter {
            name: "sign",
            reason: "must be +1 or -1",
        });
    }
    let nu = p.omega / core::f64::consts::TAU;
    let cmd = Command::<f64, 3>::new(nu, p.amplitudes, [0.0; 3], &p.biases)
        .map_err(FormationError::Cpg)?;
    let mut fish = Vec::with_capacity(n);
    for &phi1 in first_phases {
        let mut c = LinearCpg::with_gains(cmd, Gains::fixed(p.alpha, p.alpha, p.mu))
            .map_err(FormationError::Cpg)?;
        c.set_state(CpgState {
            r: p.amplitudes,
            dr: [0.0; 3],
            x: [0.0; 3],
            dx: [0.0; 3],
            phi: [phi1, phi1 + p.biases[0], phi1 + p.biases[1]],
            dphi: [p.omega; 3],
        })
        .map_err(FormationError::Cpg)?;
        fish.push(c);
    }
    let steps = libm::round(t_end / dt).max(1.0);
    let stride = libm::round(sample / dt).max(1.0);
    crate::limits::check_steps("t_end", steps)?;
    // Per sample: a time, and 3 phases and 3 angles per fish.
    crate::limits::check_recorded(
        "recorded CPG samples (samples x 6 n; raise the recording interval)",
        libm::floor(steps / stride) + 2.0,
        6 * n + 1,
    )?;
    let (steps, stride) = (steps as u64, stride as u64);
    let mut run = CoupledRun {
        n,
        times: Vec::new(),
        phases: Vec::new(),
        angles: Vec::new(),
    };
    let record = |t: f64, fish: &[LinearCpg<f64, 3>], run: &mut CoupledRun| {
        run.times.push(t);
        for f in fish {
            run.phases.extend_from_slice(&f.phases());
            run.angles.extend_from_slice(&f.theta());
        }
    };
    record(0.0, &fish, &mut run);
    let mut sc: Vec<(f64, f64)> = Vec::with_capacity(n);
    for s in 0..steps {
        let t = s as f64 * dt;
        let on = t >= p.t_on;
        sc.clear();
        sc.extend(fish.iter().map(|f| sincos(f.phases()[0])));
        for (i, f) in fish.iter_mut().enumerate() {
            let mut delta = 0.0;
            if on {
                let (si, ci) = sc[i];
                let (mut ss, mut cc) = (0.0, 0.0);
                for j in graph.neighbours(i) {
                    ss += sc[j].0;
                    cc += sc[j].1;
                }
                delta = p.sign * p.gamma * (si * cc - ci * ss);
            }
            f.step_corrected(dt, &[delta, 0.0, 0.0])
                .map_err(FormationError::Cpg)?;
        }
        if (s + 1) % stride == 0 || s + 1 == steps {
            record((s + 1) as f64 * dt, &fish, &mut run);
        }
    }
    Ok(run)
}
