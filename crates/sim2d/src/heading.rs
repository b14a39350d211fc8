//! The on-board heading hold in the tank (issue 18 part 4, thesis section
//! 7.2: sensory feedback inside the CPG): the `[heading]` table of a
//! `kind = "swim"` scenario, the identified plant for the stability check,
//! and what the run measures.
//!
//! The host sends the fish one SET_HEADING (target, gain, limit) at time
//! `t`; from then on the fish's board reads the simulated head's yaw as its
//! heading sensor every tick and steers its offset X = sat(-k e) inside the
//! CPG (`shoal_fish::FishController::set_heading_hold`). The linear loop,
//! with the fish turning at psi' = -kappa x, has the characteristic
//! polynomial s^3 + 2 beta s^2 + beta^2 s + beta^2 k kappa and is stable for
//! k < k_c = 2 beta / kappa (`shoal_cpg::feedback::HeadingLoop`).

use serde::{Deserialize, Serialize};
use shoal_cpg::feedback::HeadingLoop;

use crate::error::SimError;

/// The turn rate per unit offset kappa (rad/s per rad) of the simulated
/// fish at nu = 1 Hz with the shipped speed table, identified from the turn
/// runs of `docs/sim-calibration.md` ("Radius vs offset"): yaw rate
/// -0.227 rad/s at X = +0.25 and +0.227 at X = -0.25, the smallest offsets
/// measured, so kappa = 0.227 / 0.25 = 0.908 (the chord to X = 0.5 gives
/// 0.846: the map flattens as X grows).
pub const KAPPA_1HZ: f64 = 0.908;

/// The frequency at which [`KAPPA_1HZ`] was identified (Hz).
pub const KAPPA_FREQ_HZ: f64 = 1.0;

/// The `[heading]` table of a `kind = "swim"` scenario: the host switches
/// the fish's on-board heading hold on at time `t`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadingParams {
    /// Target heading, degrees counter-clockwise from the start heading
    /// (+x); any finite value (taken modulo 360).
    pub target_deg: f64,
    /// Feedback gain k (rad of offset per rad of heading error), in
    /// (0, 50]; below the Routh-Hurwitz bound 2 beta / kappa unless
    /// `allow_unstable`.
    pub gain: f64,
    /// Saturation of the steering offset |X| (rad), in (0, 1]; default 1.
    #[serde(default = "default_limit")]
    pub limit: f64,
    /// When the host sends the SET_HEADING (s), in [0, duration); default
    /// 1 s, after the gait's acknowledgement (a new command to a fish
    /// supersedes the retries of its pending one).
    #[serde(default = "default_t")]
    pub t: f64,
    /// The plant's turn rate per unit offset (rad/s per rad) for the
    /// stability check; absent: [`KAPPA_1HZ`], which holds only for a
    /// 1 Hz gait (another frequency must give it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kappa: Option<f64>,
    /// Accept a gain at or above the critical gain (to show the loop
    /// oscillate); default false: such a gain is an error.
    #[serde(default, skip_serializing_if = "is_false")]
    pub allow_unstable: bool,
}

fn default_limit() -> f64 {
    1.0
}

fn default_t() -> f64 {
    1.0
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// `x` reduced to [-pi, pi).
pub fn wrap_pi(x: f64) -> f64 {
    let pi = std::f64::consts::PI;
    (x + pi).rem_euclid(2.0 * pi) - pi
}

impl HeadingParams {
    /// The target heading in rad, reduced to [-pi, pi).
    pub fn target_rad(&self) -> f64 {
        wrap_pi(self.target_deg.to_radians())
    }

    /// The kappa of the stability check for a gait at `nu` Hz.
    pub fn kappa_at(&self, nu: f64) -> Result<f64, SimError> {
        match self.kappa {
            Some(k) if k.is_finite() && k > 0.0 => Ok(k),
            Some(k) => Err(SimError::param(
                "heading.kappa",
                format!("must be finite and > 0, got {k}"),
            )),
            None if (nu - KAPPA_FREQ_HZ).abs() < 1e-9 => Ok(KAPPA_1HZ),
            None => Err(SimError::param(
                "heading.kappa",
                format!(
                    "the turn rate per offset was identified at {KAPPA_FREQ_HZ} Hz only; give heading.kappa for the gait's {nu} Hz"
                ),
            )),
        }
    }

    /// The linear heading loop for a gait at `nu` Hz (beta = 11.68 nu, the
    /// CPG's offset gain of eqs. 3.11-3.12).
    pub fn closed_loop(&self, nu: f64) -> Result<HeadingLoop, SimError> {
        let beta = shoal_cpg::ALPHA_PER_HZ * nu;
        HeadingLoop::new(beta, self.kappa_at(nu)?, self.gain)
            .map_err(|e| SimError::param("heading", e.to_string()))
    }

    /// Checks the values for a run of `duration` s whose last gait is `nu`
    /// Hz (the Routh-Hurwitz bound unless `allow_unstable`).
    pub fn validate(&self, nu: f64, duration: f64) -> Result<(), SimError> {
        if !self.target_deg.is_finite() {
            return Err(SimError::param("heading.target_deg", "must be finite"));
        }
        if !(self.gain > 0.0 && self.gain <= shoal_fish::MAX_HEADING_GAIN) {
            return Err(SimError::param(
                "heading.gain",
                format!("must be in (0, 50], got {}", self.gain),
            ));
        }
        if !(self.limit > 0.0 && self.limit <= 1.0) {
            return Err(SimError::param(
                "heading.limit",
                format!("must be in (0, 1] rad, got {}", self.limit),
            ));
        }
        if !(self.t >= 0.0 && self.t < duration) {
            return Err(SimError::param(
                "heading.t",
                format!("must be in [0, duration = {duration}) s, got {}", self.t),
            ));
        }
        if nu <= 0.0 {
            return Err(SimError::param(
                "heading",
                "the hold steers a swimming fish: the last [[command]] needs freq > 0",
            ));
        }
        let l = self.closed_loop(nu)?;
        if !self.allow_unstable && !l.is_stable() {
            return Err(SimError::param(
                "heading.gain",
                format!(
                    "{} is at or above the Routh-Hurwitz critical gain 2 beta / kappa = {:.3} (beta = {:.3}/s, kappa = {:.3}/s): the loop is unstable (set allow_unstable = true to run it anyway)",
                    self.gain,
                    l.critical_gain(),
                    shoal_cpg::ALPHA_PER_HZ * nu,
                    self.kappa_at(nu)?
                ),
            ));
        }
        Ok(())
    }
}

/// What a heading-hold run measured (`--json`: `heading`). Errors are the
/// target minus the head's yaw, wrapped to [-180, 180) degrees, averaged
/// over each beat period (the head swings at the beat frequency).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HeadingSummary {
    /// Target heading (degrees, in [-180, 180)).
    pub target_deg: f64,
    /// Feedback gain k.
    pub gain: f64,
    /// Offset saturation (rad).
    pub limit: f64,
    /// The plant's kappa of the stability check (rad/s per rad).
    pub kappa: f64,
    /// The CPG's offset gain beta (1/s).
    pub beta: f64,
    /// The Routh-Hurwitz critical gain 2 beta / kappa.
    pub critical_gain: f64,
    /// The closed-loop poles' largest real part (1/s; < 0: stable).
    pub max_pole_re: f64,
    /// Heading error when the hold was switched on (degrees).
    pub initial_error_deg: f64,
    /// Mean beat-averaged error over the last quarter of the run (degrees).
    pub final_error_deg: f64,
    /// Largest |beat-averaged error| over the last quarter (degrees).
    pub final_max_abs_error_deg: f64,
    /// Peak-to-peak swing of the beat-averaged error over the last quarter
    /// (degrees).
    pub final_swing_deg: f64,
    /// The same swing over the quarter before it (degrees): a sustained or
    /// growing oscillation has `final_swing_deg` at least about this.
    pub previous_swing_deg: f64,
    /// Peak-to-peak swing of the raw (not averaged) error over the last
    /// quarter (degrees): the head's yaw within each beat, which the hold
    /// feeds back too.
    pub final_raw_swing_deg: f64,
    /// The same over the quarter before it (degrees).
    pub previous_raw_swing_deg: f64,
    /// First time after which |beat-averaged error| stays below 5 degrees
    /// (s), if it does.
    pub settle_time_s: Option<f64>,
}

/// The beat-averaged heading errors of a run and their summary.
#[derive(Debug, Clone, Default)]
pub struct HeadingTrace {
    /// (time s, beat-averaged error rad) from the hold's start.
    pub blocks: Vec<(f64, f64)>,
    /// (time s, raw error rad), every step from the hold's start.
    pub raw: Vec<(f64, f64)>,
    acc: f64,
    n: u64,
    every: u64,
}

impl HeadingTrace {
    /// A trace averaging over `every` steps (one beat period).
    pub fn new(every: u64) -> Self {
        Self {
            every: every.max(1),
            ..Self::default()
        }
    }

    /// Adds the error `e` (rad, wrapped) at time `t`.
    pub fn push(&mut self, t: f64, e: f64) {
        self.raw.push((t, e));
        self.acc += e;
        self.n += 1;
        if self.n == self.every {
            self.blocks.push((t, self.acc / self.n as f64));
            self.acc = 0.0;
            self.n = 0;
        }
    }

    /// The summary for `p` at `nu` Hz, the hold on from `t_on` to `t_end`.
    pub fn summary(
        &self,
        p: &HeadingParams,
        nu: f64,
        initial_error: f64,
        t_on: f64,
        t_end: f64,
    ) -> Result<HeadingSummary, SimError> {
        let l = p.closed_loop(nu)?;
        let span = t_end - t_on;
        let window_of = |v: &[(f64, f64)], a: f64, b: f64| -> Vec<f64> {
            v.iter()
                .filter(|(t, _)| *t >= t_on + a * span && *t <= t_on + b * span)
                .map(|b| b.1.to_degrees())
                .collect()
        };
        let last = window_of(&self.blocks, 0.75, 1.0);
        let prev = window_of(&self.blocks, 0.5, 0.75);
        let raw_last = window_of(&self.raw, 0.75, 1.0);
        let raw_prev = window_of(&self.raw, 0.5, 0.75);
        let swing = |v: &[f64]| {
            v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().cloned().fold(f64::INFINITY, f64::min)
        };
        let mean = last.iter().sum::<f64>() / last.len().max(1) as f64;
        let settle = {
            let mut t = None;
            for &(tb, e) in &self.blocks {
                if e.abs().to_degrees() >= 5.0 {
                    t = None;
                } else if t.is_none() {
                    t = Some(tb - t_on);
                }
            }
            t
        };
        Ok(HeadingSummary {
            target_deg: p.target_rad().to_degrees(),
            gain: p.gain,
            limit: p.limit,
            kappa: p.kappa_at(nu)?,
            beta: shoal_cpg::ALPHA_PER_HZ * nu,
            critical_gain: l.critical_gain(),
            max_pole_re: l
                .poles()
                .iter()
                .map(|q| q.re)
                .fold(f64::NEG_INFINITY, f64::max),
            initial_error_deg: initial_error.to_degrees(),
            final_error_deg: mean,
            final_max_abs_error_deg: last.iter().map(|e| e.abs()).fold(0.0, f64::max),
            final_swing_deg: if last.is_empty() { 0.0 } else { swing(&last) },
            previous_swing_deg: if prev.is_empty() { 0.0 } else { swing(&prev) },
            final_raw_swing_deg: if raw_last.is_empty() {
                0.0
            } else {
                swing(&raw_last)
            },
            previous_raw_swing_deg: if raw_prev.is_empty() {
                0.0
            } else {
                swing(&raw_prev)
            },
            settle_time_s: settle,
        })
    }
}
