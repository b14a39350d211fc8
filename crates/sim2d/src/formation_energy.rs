//! Formations that save energy (issue 18, part 5; docs/formation-energy.md):
//! the cost of transport of a solo fish, a leader-follower pair in line and
//! a diamond (thesis section 4.2.1, [2, 3, 2] by default) under each
//! formation controller ([`Controller`]), with the wake on, over seeds.
//!
//! * **Flume.** Every fish is held on its line with its head clamped
//!   ([`World::hold_fish`]) in water flowing at the speed `U`
//!   ([`World::set_current`]; the fish's free-swimming speed at the common
//!   frequency, measured first, or given), as in
//!   [`crate::phase_matching`]: the geometry stays exactly what the scenario
//!   says, and the cost of transport of fish i over the measured interval T
//!   is its servos' positive work over the distance the water moved past
//!   it, `CoT_i = W_i+ / (U T)` (J/m; [`crate::energy`]).
//! * **Fish and radio.** Every fish runs shoal-fish's `FishController`
//!   (the robot's on-board program) on one shared simulated radio, as the
//!   formation scenario ([`crate::formation_run`]): the host starts every
//!   fish with one broadcast SET_GAIT at `freq` and keeps the link up with
//!   its heartbeats; the fish broadcast PHASE frames in TDMA slots and
//!   couple their CPGs on the phases they receive.
//! * **Controllers.** [`Controller::Antiphase`]: eq. (4.9), the chapter-4
//!   baseline, on the formation's neighbour graph. [`Controller::Model`]:
//!   the energy-optimal lags of the vortex-phase-matching relation
//!   `phi* = a + b d` (Li et al., Nat. Commun. 11, 5408, 2020; measured by
//!   `kind = "phase_matching"`) as a phase pattern ([`Pattern`]:
//!   `psi_i = -(a + b x_i)`, `x_i` the fish's distance behind the front, or
//!   `psi_i = -c_i (a + b d)`, each column behind the one ahead; `psi = 0`
//!   at the front) set with `set_lagged_coupling` on the wake graph (each
//!   follower listens to the fish directly ahead of it).
//!   [`Controller::Seeking`]: the model's start, then each follower's
//!   on-board extremum seeker (`shoal_cpg::feedback::ExtremumSeeker`) moves
//!   its own lag to minimise its measured mean power, in slots of whole
//!   tail beats held until the coupling has locked.
//! * **Thrust balance** ([`Balance::Rail`], optional): every head on a
//!   rail ([`Hold::Rail`], free along x) and every fish keeping its station
//!   by an amplitude scale from a host-side PI on its camera-measured x,
//!   commanded with SET_CPG; U is then the rail's self-propelled speed
//!   ([`rail_speed`]) unless given.
//! * **Seeds.** Replicate k of a scenario with master seed s draws every
//!   fish's initial CPG phase uniformly in [0, 2 pi) from stream (s, k) and
//!   seeds the radio from s + k: the same k gives the same initial phases
//!   to every group and controller (a paired comparison). Nothing else is
//!   random (no radio loss unless `loss > 0`).
//!
//! Every (group, controller, replicate) is an independent deterministic
//! simulation run in parallel (rayon): the result is the same bits for any
//! thread count.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use shoal_cpg::TimeStep;
use shoal_cpg::feedback::{ExtremumSeeker, SeekerSettings};
use shoal_formation::Formation;
use shoal_link::SetCpg;
use shoal_math::wrap_pi;

use crate::board::{MAX_NEIGHBOURS, Pilot, SimTable, fish_config, radio_seed, whole_us};
use crate::camera::{Camera, CameraParams, stream};
use crate::error::SimError;
use crate::fleet::Fleet;
use crate::formation_config::{Estimator, FormationScenario};
use crate::output::{Flow, Monitor, RunOutput, Summary};
use crate::params::{FishParams, WakeParams};
use crate::phase_matching::{FREE_SWIM_DURATION, FREE_SWIM_SETTLE, flume_speed};
use crate::scenario::Scenario;
use crate::world::{HOLD_OMEGA, Hold, Pose2, World};

/// A group of fish whose cost of transport is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// One fish alone: the reference.
    Solo,
    /// A leader and a follower in line, `column_spacing` apart.
    Pair,
    /// The diamond of `diamond` (section 4.2.1), columns `column_spacing`
    /// apart, neighbours of a column `lateral_spacing` apart.
    Diamond,
}

impl Group {
    /// The group's name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Group::Solo => "solo",
            Group::Pair => "pair",
            Group::Diamond => "diamond",
        }
    }
}

/// What a fish's distance in the phase-matching relation phi* = a + b d is
/// measured from, which sets the energy controllers' phase pattern psi.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pattern {
    /// From the front: psi_i = -(a + b x_i), x_i the fish's distance behind
    /// the front column (every follower phase-matched to the front fish's
    /// wake).
    #[default]
    Front,
    /// From the column ahead: psi_i = -c_i (a + b d), c_i the fish's column
    /// and d the column spacing (every follower phase-matched to the wake
    /// of the fish directly ahead of it; the same as `front` for a pair).
    Ahead,
}

/// The formation controller of a run (issue 18, part 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind", deny_unknown_fields)]
pub enum Controller {
    /// The antiphase synchronization of chapter 4: shoal-fish's eq. (4.9)
    /// (`set_coupling`) on the formation's neighbour graph (the diamond's
    /// adjacent fish of a column and the front-left fish; the pair's two
    /// fish with each other). A struct variant without fields, so that an
    /// unknown key in its table is an error (serde ignores them after a unit
    /// variant's tag).
    Antiphase {},
    /// The energy-optimal phase pattern of the vortex-phase-matching
    /// relation phi* = a + b d: fish i at distance x_i behind the front
    /// (m) has psi_i = -(a + b x_i), the front psi = 0, and each fish locks
    /// phi_j - phi_i at psi_j - psi_i to its wake-graph neighbours
    /// (`set_lagged_coupling`; a follower lags the fish ahead of it).
    Model {
        /// a, rad: the phase-matching fit's intercept (for this geometry).
        intercept_rad: f64,
        /// b, rad/m: the fit's slope (the wake's wavenumber 2 pi f / U_wake).
        slope_rad_per_m: f64,
        /// Where the distance is measured from.
        #[serde(default)]
        pattern: Pattern,
    },
    /// The model's pattern as the start, then every follower's on-board
    /// extremum seeker (Krstic and Wang 2000) moves its own lag behind the
    /// fish ahead of it to minimise its mean positive servo power (a power
    /// sensor on board). The seeker runs in slots of `slot_beats` tail
    /// beats: the lag it applies is held over a slot, the cost is the mean
    /// power over the slot's last `slot_beats - skip_beats` beats (after
    /// the coupling has locked at the new lag: while the lag moves, the fish
    /// beats faster or slower, and that power, ~3 P dlag/dt / omega, would
    /// swamp the lag's own effect), over the power of the seeker's first
    /// slot; the dither advances 2 pi slot / dither_period per slot.
    /// Followers of column c start (c - 1) slots after `start`, so that
    /// with a dither period of 4 slots consecutive columns dither in
    /// quadrature and do not read each other's dither as their own.
    Seeking {
        /// a, rad, of the starting pattern.
        intercept_rad: f64,
        /// b, rad/m, of the starting pattern.
        slope_rad_per_m: f64,
        /// Where the starting pattern's distance is measured from.
        #[serde(default)]
        pattern: Pattern,
        /// Integrator gain k, rad per unit of relative power per s, (0, 1e4].
        gain: f64,
        /// Dither amplitude, rad, (0, pi].
        dither_rad: f64,
        /// Dither period, s: at least 2 slots, at most 600 s.
        dither_period: f64,
        /// High-pass corner of the seeker, rad/s, in (0, 2 pi / dither_period).
        highpass: f64,
        /// Tail beats per slot, 1..=100.
        slot_beats: u32,
        /// Beats at a slot's start left out of its cost, 0..slot_beats.
        skip_beats: u32,
        /// Time the seekers start, s, in [coupling_start, settle].
        start: f64,
    },
}

impl Controller {
    /// The controller's name in the table.
    pub fn name(&self) -> &'static str {
        match self {
            Controller::Antiphase {} => "antiphase",
            Controller::Model { .. } => "model",
            Controller::Seeking { .. } => "seeking",
        }
    }

    /// The phase-matching line (a, b) and pattern of an energy controller.
    fn line(&self) -> Option<(f64, f64, Pattern)> {
        match *self {
            Controller::Antiphase {} => None,
            Controller::Model {
                intercept_rad,
                slope_rad_per_m,
                pattern,
            }
            | Controller::Seeking {
                intercept_rad,
                slope_rad_per_m,
                pattern,
                ..
            } => Some((intercept_rad, slope_rad_per_m, pattern)),
        }
    }

    fn validate(&self, coupling_start: f64, settle: f64, beat: f64) -> Result<(), SimError> {
        let name = "formation_energy.controllers";
        if let Some((a, b, _)) = self.line() {
            if !(a.is_finite() && a.abs() <= 1e3) {
                return Err(SimError::param(
                    name,
                    format!("intercept_rad must be finite, |a| <= 1000, got {a}"),
                ));
            }
            if !(b.is_finite() && b.abs() <= 1e3) {
                return Err(SimError::param(
                    name,
                    format!("slope_rad_per_m must be finite, |b| <= 1000, got {b}"),
                ));
            }
        }
        if let Controller::Seeking {
            gain,
            dither_rad,
            dither_period,
            highpass,
            slot_beats,
            skip_beats,
            start,
            ..
        } = *self
        {
            if !(1..=100).contains(&slot_beats) {
                return Err(SimError::param(
                    name,
                    format!("slot_beats must be in 1..=100, got {slot_beats}"),
                ));
            }
            if skip_beats >= slot_beats {
                return Err(SimError::param(
                    name,
                    format!("skip_beats must be below slot_beats ({slot_beats}), got {skip_beats}"),
                ));
            }
            let slot = f64::from(slot_beats) * beat;
            if !(gain.is_finite() && gain > 0.0 && gain <= 1e4) {
                return Err(SimError::param(
                    name,
                    format!("gain must be in (0, 1e4], got {gain}"),
                ));
            }
            if !(dither_rad.is_finite() && dither_rad > 0.0 && dither_rad <= std::f64::consts::PI) {
                return Err(SimError::param(
                    name,
                    format!("dither_rad must be in (0, pi], got {dither_rad}"),
                ));
            }
            if !(dither_period.is_finite() && dither_period >= 2.0 * slot && dither_period <= 600.0)
            {
                return Err(SimError::param(
                    name,
                    format!(
                        "dither_period must be in [2 slots = {:.3} s, 600 s], got {dither_period}",
                        2.0 * slot
                    ),
                ));
            }
            let wd = std::f64::consts::TAU / dither_period;
            if !(highpass.is_finite() && highpass > 0.0 && highpass < wd) {
                return Err(SimError::param(
                    name,
                    format!(
                        "highpass must be in (0, 2 pi / dither_period = {wd:.4}) rad/s, got {highpass}"
                    ),
                ));
            }
            if !(start.is_finite() && start >= coupling_start && start <= settle) {
                return Err(SimError::param(
                    name,
                    format!(
                        "start must be in [coupling_start = {coupling_start}, settle = {settle}] s, got {start}"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// How the fish are held in the flume (`formation_energy.balance`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Balance {
    /// Every head clamped ([`World::hold_fish`]): the power at equal
    /// kinematics, no thrust balance (the default; the results of the
    /// clamped comparison, bit for bit).
    #[default]
    Held,
    /// A thrust balance: from `release` every head is on a rail along the
    /// swimming direction ([`Hold::Rail`]: free in x, held in y and
    /// heading), and every fish keeps its station by an amplitude scale
    /// from a host-side PI controller on its camera-measured x error,
    /// commanded over the radio with SET_CPG (R_i of eqs. 3.5-3.8 = the
    /// scale times the transition layer's amplitudes at `freq`).
    Rail(RailSettings),
}

impl Balance {
    /// Whether the fish are clamped.
    pub fn is_held(&self) -> bool {
        matches!(self, Balance::Held)
    }
}

/// The station keeping of [`Balance::Rail`]: per fish, every
/// `command_period` the host takes the mean x of the camera frames since
/// the last command (the overhead camera of section 2.2: 40 ms frames,
/// white position noise `camera_noise`), the error e = x_station - x
/// (m, > 0: behind its station), and commands the amplitude scale
/// `s = 1 + kp e + ki integral(e dt)`, limited to [scale_min, scale_max]
/// (the integral is frozen while the scale is at a limit: no wind-up).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RailSettings {
    /// Proportional gain, amplitude scale per m of station error, [0, 100].
    pub kp: f64,
    /// Integral gain, amplitude scale per m s, [0, 100]; kp + ki > 0.
    pub ki: f64,
    /// Time the heads go from clamped onto the rail and the station
    /// keeping starts, s, in [0, settle).
    pub release: f64,
    /// Period of the SET_CPG commands, s: whole camera frames (40 ms), in
    /// [0.04, 2].
    pub command_period: f64,
    /// Smallest amplitude scale, (0, 1].
    pub scale_min: f64,
    /// Largest amplitude scale, [1, 2].
    pub scale_max: f64,
    /// Standard deviation of the camera's position noise, m, [0, 0.05].
    pub camera_noise: f64,
}

impl Default for RailSettings {
    fn default() -> Self {
        Self {
            kp: 4.0,
            ki: 1.0,
            release: 2.0,
            command_period: 0.4,
            scale_min: 0.5,
            scale_max: 2.0,
            camera_noise: CameraParams::default().position_noise,
        }
    }
}

impl RailSettings {
    /// Camera frames per command.
    fn frames(&self) -> u64 {
        (self.command_period / CameraParams::default().period).round() as u64
    }

    fn validate(&self, settle: f64, dt: f64) -> Result<(), SimError> {
        let name = "formation_energy.balance.rail";
        let err = |m: String| Err(SimError::param(name, m));
        if !(self.kp.is_finite() && (0.0..=100.0).contains(&self.kp)) {
            return err(format!("kp must be in [0, 100] /m, got {}", self.kp));
        }
        if !(self.ki.is_finite() && (0.0..=100.0).contains(&self.ki)) {
            return err(format!("ki must be in [0, 100] /(m s), got {}", self.ki));
        }
        if self.kp + self.ki <= 0.0 {
            return err("kp and ki are both 0: nothing keeps station".into());
        }
        if !(self.release.is_finite() && self.release >= 0.0 && self.release < settle) {
            return err(format!(
                "release must be in [0, settle = {settle}) s, got {}",
                self.release
            ));
        }
        let frame = CameraParams::default().period;
        let k = self.command_period / frame;
        if !(self.command_period.is_finite()
            && (frame..=2.0).contains(&self.command_period)
            && (k - k.round()).abs() < 1e-6)
        {
            return err(format!(
                "command_period must be whole camera frames ({frame} s) in [{frame}, 2] s, got {}",
                self.command_period
            ));
        }
        if !(self.scale_min.is_finite() && self.scale_min > 0.0 && self.scale_min <= 1.0) {
            return err(format!(
                "scale_min must be in (0, 1], got {}",
                self.scale_min
            ));
        }
        if !(self.scale_max.is_finite() && (1.0..=2.0).contains(&self.scale_max)) {
            return err(format!(
                "scale_max must be in [1, 2], got {}",
                self.scale_max
            ));
        }
        if !(self.camera_noise.is_finite() && (0.0..=0.05).contains(&self.camera_noise)) {
            return err(format!(
                "camera_noise must be in [0, 0.05] m, got {}",
                self.camera_noise
            ));
        }
        if HOLD_OMEGA * dt > 0.5 {
            return err(format!(
                "a rail needs dt <= {} s (its explicit lateral damping), got {dt}",
                0.5 / HOLD_OMEGA
            ));
        }
        Ok(())
    }
}

/// `[formation_energy]`: the comparison's groups, controllers, geometry,
/// coupling, radio and seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormationEnergyScenario {
    /// The groups measured (1 to 3, no repeats).
    pub groups: Vec<Group>,
    /// The controllers compared (1 to 8).
    pub controllers: Vec<Controller>,
    /// Replicates per group and controller (2 to 64): the confidence
    /// intervals are over them.
    pub seeds: usize,
    /// Common tail-beat (CPG) frequency of every fish, Hz, in [0.5, 3].
    pub freq: f64,
    /// Flume speed U, m/s, in (0, 2]; absent: the fish's free-swimming
    /// speed at `freq`, measured first (12 s in open water, the last 6 s).
    pub speed: Option<f64>,
    /// Head-to-head distance of consecutive columns (the pair's distance),
    /// body lengths, in (1, 10].
    pub column_spacing: f64,
    /// Distance between adjacent fish of a diamond's column, m, in
    /// [0.2, 2] (the fish are held on their lines, so only their beating
    /// tails need room).
    pub lateral_spacing: f64,
    /// Column lengths of the diamond, front first (`Formation::diamond`).
    pub diamond: Vec<usize>,
    /// Coupling gain gamma of every controller, 1/s, in (0, 20].
    pub gamma: f64,
    /// Time the coupling is switched on, s, in [0, settle).
    pub coupling_start: f64,
    /// Start of the measured interval, s: the cost of transport covers
    /// [settle, duration], at least one tail beat.
    pub settle: f64,
    /// PHASE broadcasts per fish per second, Hz, in (0, 100].
    pub rate: f64,
    /// Baud rate (8N1) of the shared radio.
    pub baud: u32,
    /// Radio latency after a frame's last byte, s, in [0, 1].
    pub delay: f64,
    /// Bits of a turn the broadcast phase is quantized to (1..=16).
    pub bits: u32,
    /// Probability that a frame is lost for a receiver, [0, 1).
    pub loss: f64,
    /// The receivers' phase estimate.
    pub estimator: Estimator,
    /// Clamped fish (`"held"`, the default) or a thrust balance
    /// (`{ rail = { ... } }`: free along x, station keeping by amplitude).
    pub balance: Balance,
}

impl Default for FormationEnergyScenario {
    fn default() -> Self {
        Self {
            groups: vec![Group::Solo, Group::Pair, Group::Diamond],
            controllers: vec![
                Controller::Antiphase {},
                Controller::Model {
                    intercept_rad: DEFAULT_INTERCEPT_RAD,
                    slope_rad_per_m: DEFAULT_SLOPE_RAD_PER_M,
                    pattern: Pattern::Ahead,
                },
            ],
            seeds: 5,
            freq: 2.5,
            speed: None,
            column_spacing: 1.4,
            lateral_spacing: 0.3,
            diamond: vec![2, 3, 2],
            gamma: 6.0,
            coupling_start: 1.0,
            settle: 10.0,
            rate: 10.0,
            baud: 115_200,
            delay: 0.02,
            bits: 16,
            loss: 0.0,
            estimator: Estimator::Sample,
            balance: Balance::Held,
        }
    }
}

/// The intercept a of the phase-matching line for the cost of transport
/// (positive power) at 2.5 Hz, 1.4 body lengths: -10.7 rad, measured by a
/// sweep of the model's intercept with this experiment
/// (docs/formation-energy.md, "The intercept"); the sweep of
/// `scenarios/phase_matching.toml` minimises net power and finds -15.65 rad.
pub const DEFAULT_INTERCEPT_RAD: f64 = -10.7;
/// The slope b of `scenarios/phase_matching.toml`'s fit, rad/m (0.96 of
/// 2 pi f / U_wake).
pub const DEFAULT_SLOPE_RAD_PER_M: f64 = 37.78;
/// Most replicates.
pub const MAX_SEEDS: usize = 64;
/// Most controllers compared.
pub const MAX_CONTROLLERS: usize = 8;

impl FormationEnergyScenario {
    /// The radio settings as the formation scenario's (for its TDMA schedule
    /// and estimator).
    fn radio_scenario(&self) -> FormationScenario {
        FormationScenario {
            rate: self.rate,
            baud: self.baud,
            delay: self.delay,
            bits: self.bits,
            loss: self.loss,
            estimator: self.estimator,
            ..FormationScenario::default()
        }
    }

    /// Checks every value against the run's `duration` and step `dt`.
    pub fn validate(&self, duration: f64, dt: f64) -> Result<(), SimError> {
        let p = |n: &str| format!("formation_energy.{n}");
        if self.groups.is_empty() || self.groups.len() > 3 {
            return Err(SimError::param(
                &p("groups"),
                "needs 1 to 3 of \"solo\", \"pair\", \"diamond\"",
            ));
        }
        for (k, g) in self.groups.iter().enumerate() {
            if self.groups[..k].contains(g) {
                return Err(SimError::param(
                    &p("groups"),
                    format!("{:?} is listed twice", g.name()),
                ));
            }
        }
        if self.controllers.is_empty() || self.controllers.len() > MAX_CONTROLLERS {
            return Err(SimError::param(
                &p("controllers"),
                format!("needs 1 to {MAX_CONTROLLERS} controllers"),
            ));
        }
        if !(2..=MAX_SEEDS).contains(&self.seeds) {
            return Err(SimError::param(
                &p("seeds"),
                format!(
                    "must be in 2..={MAX_SEEDS} (a confidence interval needs two), got {}",
                    self.seeds
                ),
            ));
        }
        if !(self.freq.is_finite() && (0.5..=3.0).contains(&self.freq)) {
            return Err(SimError::param(
                &p("freq"),
                format!("must be in [0.5, 3.0] Hz, got {}", self.freq),
            ));
        }
        if let Some(u) = self.speed
            && !(u.is_finite() && u > 0.0 && u <= 2.0)
        {
            return Err(SimError::param(
                &p("speed"),
                format!("must be in (0, 2] m/s, got {u}"),
            ));
        }
        if !(self.column_spacing.is_finite()
            && self.column_spacing > 1.0
            && self.column_spacing <= 10.0)
        {
            return Err(SimError::param(
                &p("column_spacing"),
                format!(
                    "must be in (1, 10] body lengths (head to head: the fish must not overlap), got {}",
                    self.column_spacing
                ),
            ));
        }
        if !(self.lateral_spacing.is_finite() && (0.2..=2.0).contains(&self.lateral_spacing)) {
            return Err(SimError::param(
                &p("lateral_spacing"),
                format!("must be in [0.2, 2] m, got {}", self.lateral_spacing),
            ));
        }
        let f = Formation::diamond(&self.diamond).map_err(|e| SimError::param(&p("diamond"), e))?;
        if !(2..=14).contains(&f.len()) {
            return Err(SimError::param(
                &p("diamond"),
                format!("needs 2..=14 fish, got {}", f.len()),
            ));
        }
        if !(self.gamma.is_finite() && self.gamma > 0.0 && self.gamma <= 20.0) {
            return Err(SimError::param(
                &p("gamma"),
                format!("must be in (0, 20] /s, got {}", self.gamma),
            ));
        }
        let beat = 1.0 / self.freq;
        if !(self.settle.is_finite() && self.settle >= 0.0 && self.settle + beat <= duration) {
            return Err(SimError::param(
                &p("settle"),
                format!(
                    "must be in [0, duration - one tail beat = {:.3}] s, got {}",
                    duration - beat,
                    self.settle
                ),
            ));
        }
        if !(self.coupling_start.is_finite()
            && self.coupling_start >= 0.0
            && self.coupling_start < self.settle)
        {
            return Err(SimError::param(
                &p("coupling_start"),
                format!(
                    "must be in [0, settle = {}) s, got {}",
                    self.settle, self.coupling_start
                ),
            ));
        }
        if !(self.rate.is_finite() && self.rate > 0.0 && self.rate <= 100.0) {
            return Err(SimError::param(
                &p("rate"),
                format!("must be in (0, 100] Hz, got {}", self.rate),
            ));
        }
        let rs = self.radio_scenario();
        rs.radio()
            .validate_named(&p("baud"), &p("delay"), &p("loss"), "bit_error_rate")?;
        if !(1..=16).contains(&self.bits) {
            return Err(SimError::param(
                &p("bits"),
                format!("must be in 1..=16, got {}", self.bits),
            ));
        }
        let dt_us = whole_us("dt", dt)?;
        rs.tdma(f.len(), dt, dt_us)
            .map_err(|e| SimError::param(&p("rate"), e.to_string()))?;
        for c in &self.controllers {
            c.validate(self.coupling_start, self.settle, beat)?;
        }
        if let Balance::Rail(r) = &self.balance {
            r.validate(self.settle, dt)?;
        }
        Ok(())
    }
}

/// Where the fish of a group are and whom they listen to.
#[derive(Debug, Clone, PartialEq)]
struct Layout {
    /// Joint-1 points, heading +x (the water flows toward -x).
    poses: Vec<Pose2>,
    /// Distance behind the front, m.
    behind: Vec<f64>,
    /// Column (0 = front).
    column: Vec<usize>,
    /// The formation's neighbour graph (eq. 4.9's).
    graph: Vec<Vec<usize>>,
    /// The wake graph: a follower's neighbours are the fish of the column
    /// ahead one lattice half-step to either side (the pair's follower: the
    /// leader); a front fish's are the adjacent fish of its column.
    wake: Vec<Vec<usize>>,
}

impl Layout {
    fn new(group: Group, fe: &FormationEnergyScenario, body: f64) -> Result<Self, SimError> {
        let d = fe.column_spacing * body;
        match group {
            Group::Solo => Ok(Self {
                poses: vec![Pose2::default()],
                behind: vec![0.0],
                column: vec![0],
                graph: vec![vec![]],
                wake: vec![vec![]],
            }),
            Group::Pair => Ok(Self {
                poses: vec![
                    Pose2::default(),
                    Pose2 {
                        x: -d,
                        y: 0.0,
                        heading: 0.0,
                    },
                ],
                behind: vec![0.0, d],
                column: vec![0, 1],
                graph: vec![vec![1], vec![0]],
                wake: vec![vec![], vec![0]],
            }),
            Group::Diamond => {
                let f = Formation::diamond(&fe.diamond)
                    .map_err(|e| SimError::param("formation_energy.diamond", e))?;
                let pos = f.positions();
                let poses = pos
                    .iter()
                    .map(|p| Pose2 {
                        x: -(p.column as f64) * d,
                        y: -(p.lateral as f64) * fe.lateral_spacing / 2.0,
                        heading: 0.0,
                    })
                    .collect();
                let wake = pos
                    .iter()
                    .map(|p| {
                        pos.iter()
                            .enumerate()
                            .filter(|(_, q)| {
                                if p.column == 0 {
                                    q.column == 0 && (q.lateral - p.lateral).abs() == 2
                                } else {
                                    q.column + 1 == p.column && (q.lateral - p.lateral).abs() == 1
                                }
                            })
                            .map(|(j, _)| j)
                            .collect()
                    })
                    .collect();
                Ok(Self {
                    poses,
                    behind: pos.iter().map(|p| p.column as f64 * d).collect(),
                    column: pos.iter().map(|p| p.column).collect(),
                    graph: f.neighbour_lists(),
                    wake,
                })
            }
        }
    }

    fn len(&self) -> usize {
        self.poses.len()
    }
}

/// What one run measured, per fish.
#[derive(Debug, Clone, PartialEq)]
struct RunResult {
    /// Positive work over the measured interval, J.
    positive: Vec<f64>,
    /// Net work, J.
    net: Vec<f64>,
    /// Mean lag behind the wake-graph neighbours ahead (circular mean of
    /// phi_j - phi_i over the measured beats), rad; None for front fish.
    lag: Vec<Option<f64>>,
    /// The seekers' final estimates, rad (followers of a seeking run).
    learned: Vec<Option<f64>>,
    /// On a rail: per fish, the mean amplitude scale commanded, the mean
    /// and the RMS of the true station error x - x_station (m) and the mean
    /// axial wake velocity at mid-body (m/s, + along the heading) over the
    /// camera frames of the measured interval.
    station: Vec<Option<(f64, f64, f64, f64)>>,
}

/// Everything a run needs.
struct Setup<'a> {
    fe: &'a FormationEnergyScenario,
    fish: &'a FishParams,
    wake: &'a WakeParams,
    table: &'a SimTable,
    dt: f64,
    speed: f64,
    total: u64,
    settle_step: u64,
    coupling_step: u64,
    beat_steps: u64,
    seed: u64,
}

/// Sum of three servos.
fn sum3(w: [f64; 3]) -> f64 {
    w[0] + w[1] + w[2]
}

/// The lags chi_ij of fish i to its neighbours `nbrs` under pattern psi.
fn pattern_lags(psi: &[f64], i: usize, nbrs: &[usize]) -> [f64; MAX_NEIGHBOURS] {
    let mut lags = [0.0; MAX_NEIGHBOURS];
    for (l, &j) in lags.iter_mut().zip(nbrs) {
        *l = psi[j] - psi[i];
    }
    lags
}

impl Setup<'_> {
    fn run(
        &self,
        layout: &Layout,
        ctl: &Controller,
        replicate: usize,
    ) -> Result<RunResult, SimError> {
        let n = layout.len();
        let fe = self.fe;
        let mut w = World::new(self.dt)?;
        w.set_wake(self.wake.clone())?;
        w.set_current([-self.speed, 0.0])?;
        for p in &layout.poses {
            let i = w.add_fish(self.fish.clone(), *p)?;
            w.hold_fish(i)?;
        }
        let dt_us = whole_us("dt", self.dt)?;
        let rs = fe.radio_scenario();
        let tdma = rs.tdma(n, self.dt, dt_us)?;
        let mut configs = Vec::with_capacity(n);
        for i in 0..n {
            let mut c = fish_config(i, dt_us)?;
            c.phase_period_us = tdma.period_us;
            c.phase_offset_us = tdma.start_us + i as u32 * tdma.slot_us;
            c.phase_bits = fe.bits as u8;
            configs.push(c);
        }
        let cfg = rs
            .radio()
            .config(radio_seed(self.seed.wrapping_add(replicate as u64)));
        let mut fleet = Fleet::new(&configs, self.table, cfg, dt_us, Some(tdma.rounds))?;
        // The initial phases: the first n of 14 draws, the same for every
        // group and controller of this replicate.
        let mut rng = stream(self.seed, replicate as u64, 7);
        let phi0: Vec<f64> = (0..14)
            .map(|_| rand::RngExt::random::<f64>(&mut rng) * std::f64::consts::TAU)
            .collect();
        for (i, &phi) in phi0.iter().take(n).enumerate() {
            if let Some(c) = fleet.controller_mut(i) {
                c.shift_phases(phi)?;
            }
        }
        fleet.broadcast(fe.freq, 0.0, 0)?;
        // The thrust balance: the transition layer's command at `freq` (the
        // amplitudes the scale multiplies), the camera and the PI states.
        let mut rail = match fe.balance {
            Balance::Held => None,
            Balance::Rail(r) => {
                let layer = fleet
                    .controller(0)
                    .ok_or_else(|| SimError::param("fish", "no fish"))?
                    .layer();
                let base = layer.command(fe.freq, 0.0)?;
                let cam = Camera::new(
                    CameraParams {
                        position_noise: r.camera_noise,
                        ..CameraParams::default()
                    },
                    stream(self.seed, replicate as u64, 11),
                )?;
                Some((r, base, cam))
            }
        };
        let release_step = rail
            .as_ref()
            .map_or(u64::MAX, |(r, ..)| (r.release / self.dt).round() as u64);
        let mut keepers = vec![Keeper::default(); n];
        let mut frames_since_release = 0u64;
        let estimator = rs.fish_estimator();
        let addr = |l: &[usize]| -> Vec<u8> { l.iter().map(|&j| (j + 1) as u8).collect() };
        let graph_addr: Vec<Vec<u8>> = layout.graph.iter().map(|l| addr(l)).collect();
        let wake_addr: Vec<Vec<u8>> = layout.wake.iter().map(|l| addr(l)).collect();
        let body = self.fish.body.total_length();
        let d = fe.column_spacing * body;
        let psi: Vec<f64> = match ctl.line() {
            Some((a, b, pattern)) => layout
                .behind
                .iter()
                .zip(&layout.column)
                .map(|(&x, &c)| match (c, pattern) {
                    (0, _) => 0.0,
                    (_, Pattern::Front) => -(a + b * x),
                    (_, Pattern::Ahead) => -(c as f64) * (a + b * d),
                })
                .collect(),
            None => vec![0.0; n],
        };
        // The seekers (followers of a seeking run), each starting from the
        // model's lag behind the fish ahead.
        let mut seekers: Vec<Option<ExtremumSeeker<f64>>> = vec![None; n];
        // Per fish: the slot in which its seeker starts (u64::MAX: none).
        let mut seek_slot = vec![u64::MAX; n];
        let (mut slot_beats, mut skip_beats) = (1u64, 0u64);
        if let Controller::Seeking {
            gain,
            dither_rad,
            dither_period,
            highpass,
            slot_beats: sb,
            skip_beats: kb,
            start,
            ..
        } = *ctl
        {
            slot_beats = u64::from(sb);
            skip_beats = u64::from(kb);
            let slot_steps = slot_beats * self.beat_steps;
            let first = ((start / self.dt).round() as u64).div_ceil(slot_steps);
            let settings = SeekerSettings {
                gain,
                dither_amplitude: dither_rad,
                dither_frequency: std::f64::consts::TAU / dither_period,
                highpass,
            };
            for i in 0..n {
                if layout.column[i] > 0
                    && let Some(&j) = layout.wake[i].first()
                {
                    seekers[i] = Some(ExtremumSeeker::new(settings, psi[j] - psi[i])?);
                    seek_slot[i] = first + (layout.column[i] as u64 - 1);
                }
            }
        }
        let slot_dt = TimeStep::new((slot_beats * self.beat_steps) as f64 * self.dt)?;
        let mut reference = vec![f64::NAN; n];
        // Positive work at the start of each fish's measured part of the slot.
        let mut slot_work = vec![0.0; n];
        let mut start_work = vec![(0.0, 0.0); n];
        let mut lag_sums = vec![(0.0, 0.0, 0u64); n];
        for k in 0..self.total {
            if k == self.coupling_step {
                for i in 0..n {
                    let Some(c) = fleet.controller_mut(i) else {
                        continue;
                    };
                    match ctl {
                        Controller::Antiphase {} => {
                            c.set_coupling(fe.gamma, &graph_addr[i], estimator)?
                        }
                        Controller::Model { .. } | Controller::Seeking { .. } => {
                            let lags = pattern_lags(&psi, i, &layout.wake[i]);
                            c.set_lagged_coupling(
                                fe.gamma,
                                &wake_addr[i],
                                &lags[..layout.wake[i].len()],
                                estimator,
                            )?
                        }
                    }
                }
            }
            fleet.step(k * u64::from(dt_us))?;
            fleet.apply(&mut w)?;
            w.step()?;
            let done = k + 1;
            if let Some((r, base, cam)) = rail.as_mut() {
                if done == release_step {
                    for i in 0..n {
                        w.hold_fish_as(i, Hold::Rail)?;
                    }
                }
                if cam.due(&w) {
                    let obs = cam.capture(&w);
                    if done >= release_step {
                        for o in &obs {
                            keepers[o.fish].x_sum += o.x;
                            keepers[o.fish].frames += 1;
                        }
                        frames_since_release += 1;
                        if frames_since_release.is_multiple_of(r.frames()) {
                            let now_us = done * u64::from(dt_us);
                            for (i, kp) in keepers.iter_mut().enumerate() {
                                let scale = kp.update(r, layout.poses[i].x);
                                let a = base.amplitudes();
                                let p = base.pattern();
                                let cpg = SetCpg::new(
                                    fe.freq,
                                    [scale * a[0], scale * a[1], scale * a[2]],
                                    [p[1], p[2]],
                                    *base.offsets(),
                                )?;
                                fleet.command_cpg(i, cpg, now_us)?;
                            }
                        }
                    }
                    if done > self.settle_step {
                        for (i, kp) in keepers.iter_mut().enumerate() {
                            if let Some((pose, _)) = w.fish_pose(i) {
                                let e = pose.x - layout.poses[i].x;
                                // The wake's axial velocity at mid-body
                                // (half a body length behind the head).
                                let mid = [pose.x - 0.5 * body, pose.y];
                                let uw = w.flow_at(i, mid)[0] + self.speed;
                                kp.stats.0 += kp.scale;
                                kp.stats.1 += e;
                                kp.stats.2 += e * e;
                                kp.stats.3 += uw;
                                kp.stats.4 += 1;
                            }
                        }
                    }
                }
            }
            if done == self.settle_step {
                for (i, f) in w.fish().iter().enumerate() {
                    start_work[i] = (sum3(f.positive_work()), sum3(f.work()));
                }
            }
            if done % self.beat_steps != 0 {
                continue;
            }
            // Once per tail beat: the seekers' power sensor, the lags.
            let beat = done / self.beat_steps;
            let (slot, in_slot) = (beat / slot_beats, beat % slot_beats);
            for i in 0..n {
                let wp = sum3(w.fish()[i].positive_work());
                if in_slot == 0
                    && slot > seek_slot[i]
                    && let Some(s) = seekers[i].as_mut()
                {
                    // The slot that just ended: its last beats' mean power.
                    let span = ((slot_beats - skip_beats) * self.beat_steps) as f64 * self.dt;
                    let power = (wp - slot_work[i]) / span;
                    if reference[i].is_nan() {
                        reference[i] = power;
                    }
                    let theta = s.update(power / reference[i], slot_dt);
                    let nb = layout.wake[i].len();
                    let lags = [theta; MAX_NEIGHBOURS];
                    if let Some(c) = fleet.controller_mut(i) {
                        c.set_lagged_coupling(fe.gamma, &wake_addr[i], &lags[..nb], estimator)?;
                    }
                }
                if in_slot == skip_beats {
                    slot_work[i] = wp;
                }
                if done > self.settle_step && layout.column[i] > 0 {
                    let phi_i = fleet.phases(i)[0];
                    let acc = &mut lag_sums[i];
                    for &j in &layout.wake[i] {
                        let d = fleet.phases(j)[0] - phi_i;
                        acc.0 += d.cos();
                        acc.1 += d.sin();
                        acc.2 += 1;
                    }
                }
            }
        }
        let fish = w.fish();
        Ok(RunResult {
            positive: (0..n)
                .map(|i| sum3(fish[i].positive_work()) - start_work[i].0)
                .collect(),
            net: (0..n)
                .map(|i| sum3(fish[i].work()) - start_work[i].1)
                .collect(),
            lag: lag_sums
                .iter()
                .map(|&(c, s, m)| (m > 0).then(|| s.atan2(c)))
                .collect(),
            learned: seekers
                .iter()
                .map(|s| s.as_ref().map(|s| wrap_pi(s.estimate())))
                .collect(),
            station: keepers
                .iter()
                .map(|k| {
                    let (sc, e, e2, uw, m) = k.stats;
                    (m > 0).then(|| {
                        let m = m as f64;
                        (sc / m, e / m, (e2 / m).sqrt(), uw / m)
                    })
                })
                .collect(),
        })
    }
}

/// One fish's station keeping on a rail ([`RailSettings`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Keeper {
    /// Sum and count of the camera's x since the last command.
    x_sum: f64,
    frames: u64,
    /// Integral of the error, m s.
    integral: f64,
    /// The scale in force (the last commanded).
    scale: f64,
    /// Over the measured interval: sums of the scale, the true error, its
    /// square and the wake's axial velocity at mid-body, and the frames.
    stats: (f64, f64, f64, f64, u64),
}

impl Default for Keeper {
    fn default() -> Self {
        Self {
            x_sum: 0.0,
            frames: 0,
            integral: 0.0,
            scale: 1.0,
            stats: (0.0, 0.0, 0.0, 0.0, 0),
        }
    }
}

impl Keeper {
    /// The PI step of a command: the error of the frames' mean x against
    /// `station`, the integral (frozen at a limit) and the new scale.
    fn update(&mut self, r: &RailSettings, station: f64) -> f64 {
        if self.frames > 0 {
            let e = station - self.x_sum / self.frames as f64;
            let trial = self.integral + e * r.command_period;
            let s = 1.0 + r.kp * e + r.ki * trial;
            if (r.scale_min..=r.scale_max).contains(&s) {
                self.integral = trial;
                self.scale = s;
            } else {
                self.scale =
                    (1.0 + r.kp * e + r.ki * self.integral).clamp(r.scale_min, r.scale_max);
            }
        }
        self.x_sum = 0.0;
        self.frames = 0;
        self.scale
    }
}

/// Two-sided 95 % quantile of Student's t with `nu` degrees of freedom
/// (table to 30, the Cornish-Fisher expansion beyond).
pub fn t_975(nu: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match nu {
        0 => f64::NAN,
        1..=30 => T[nu - 1],
        _ => {
            let z: f64 = 1.959_964;
            let v = nu as f64;
            z + (z.powi(3) + z) / (4.0 * v)
                + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
        }
    }
}

/// Mean and 95 % confidence half-width (Student's t) of `x`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// Mean.
    pub mean: f64,
    /// Half-width of the 95 % confidence interval of the mean.
    pub ci95: f64,
}

impl Estimate {
    /// Of samples `x` (at least two for a finite half-width).
    pub fn of(x: &[f64]) -> Self {
        let n = x.len();
        let mean = x.iter().sum::<f64>() / n.max(1) as f64;
        let ci95 = if n >= 2 {
            let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
            t_975(n - 1) * (var / n as f64).sqrt()
        } else {
            f64::NAN
        };
        Self { mean, ci95 }
    }

    /// Upper end of the interval.
    pub fn upper(&self) -> f64 {
        self.mean + self.ci95
    }

    /// Lower end of the interval.
    pub fn lower(&self) -> f64 {
        self.mean - self.ci95
    }
}

/// One fish of one group under one controller, over the replicates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FishCot {
    /// Fish index in the group (0 = front; the diamond's labels).
    pub fish: usize,
    /// Column (0 = front).
    pub column: usize,
    /// Cost of transport (positive work / (U T)), J/m.
    pub cot_j_m: Estimate,
    /// The same from net work, J/m.
    pub net_cot_j_m: Estimate,
    /// Per replicate, J/m.
    pub cot_per_seed: Vec<f64>,
    /// Mean lag behind the wake-graph neighbours ahead (phi_j - phi_i,
    /// circular mean over the measured beats, rad in (-pi, pi]), averaged
    /// over the replicates; null for a front fish.
    pub lag_rad: Option<f64>,
    /// The extremum seekers' final lag estimates per replicate, rad (seeking
    /// runs' followers).
    pub learned_lag_rad: Option<Vec<f64>>,
    /// On a rail: the station keeping over the measured interval (absent
    /// for held fish).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub station: Option<Station>,
}

/// One fish's station keeping on a rail over the measured interval, over
/// the replicates.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Station {
    /// Mean amplitude scale commanded (1: the transition layer's R_i at
    /// `freq`).
    pub amplitude_scale: Estimate,
    /// Per replicate.
    pub amplitude_scale_per_seed: Vec<f64>,
    /// Mean true station error x - x_station, m (> 0: ahead).
    pub error_m: Estimate,
    /// Largest RMS station error of a replicate, m.
    pub rms_error_max_m: f64,
    /// Mean axial velocity of the other fish's wake at the fish's mid-body
    /// (half a body length behind the head), m/s, + along the heading (a
    /// tailwind), - a headwind (the flume's current excluded).
    pub wake_axial_m_s: Estimate,
}

/// One group under one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GroupCot {
    /// The group.
    pub group: Group,
    /// The controller's name.
    pub controller: String,
    /// The controller and its data.
    pub settings: Controller,
    /// Per fish.
    pub fish: Vec<FishCot>,
    /// Mean cost of transport of the group's fish (the mean per replicate,
    /// its interval over the replicates), J/m.
    pub group_mean_j_m: Estimate,
    /// Mean cost of transport of the followers (columns behind the front);
    /// null for the solo fish.
    pub follower_mean_j_m: Option<Estimate>,
}

/// The comparison's result (the summary's `formation_energy`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FormationEnergySummary {
    /// Common tail-beat frequency f, Hz.
    pub freq_hz: f64,
    /// Flume speed U, m/s.
    pub flume_speed_m_s: f64,
    /// Whether U was measured (free swimming) or given.
    pub flume_speed_measured: bool,
    /// Body length L, m.
    pub body_length_m: f64,
    /// Column spacing, m (head to head).
    pub column_spacing_m: f64,
    /// Lateral spacing of a column's neighbours, m.
    pub lateral_spacing_m: f64,
    /// Replicates per group and controller.
    pub seeds: usize,
    /// How the fish were held (absent: clamped).
    #[serde(skip_serializing_if = "Balance::is_held")]
    pub balance: Balance,
    /// Length of the measured interval T, s.
    pub measured_s: f64,
    /// One entry per (group, controller), groups outermost.
    pub results: Vec<GroupCot>,
}

impl FormationEnergySummary {
    /// The result of `group` under the first controller named `controller`.
    pub fn get(&self, group: Group, controller: &str) -> Option<&GroupCot> {
        self.results
            .iter()
            .find(|r| r.group == group && r.controller == controller)
    }

    /// The table: group x controller x fish, CoT mean +- 95 % CI, and the
    /// group and follower means.
    pub fn table(&self) -> String {
        let mut s = format!(
            "cost of transport (J/m, positive servo work / (U T)), mean +- 95 % CI over {} seeds; f = {} Hz, U = {:.4} m/s, T = {:.1} s, columns {:.3} m, lateral {:.3} m\n",
            self.seeds,
            self.freq_hz,
            self.flume_speed_m_s,
            self.measured_s,
            self.column_spacing_m,
            self.lateral_spacing_m
        );
        let rail = !self.balance.is_held();
        if rail {
            s.push_str("fish on a rail (thrust balance): station kept by the amplitude scale; x err = true x - station, mean over the measured interval; rms max = largest RMS error of a seed; wake = the other fish's wake, axial velocity at mid-body (- a headwind)\n");
        }
        s.push_str(&format!(
            "  {:<8} {:<10} {:<14} {:>18} {:>10}",
            "group", "controller", "fish", "CoT J/m", "lag rad"
        ));
        if rail {
            s.push_str(&format!(
                " {:>18} {:>16} {:>11} {:>10}",
                "amplitude scale", "x err mm", "rms max mm", "wake mm/s"
            ));
        }
        s.push('\n');
        let pm = |e: &Estimate| format!("{:.4} +- {:.4}", e.mean, e.ci95);
        for r in &self.results {
            for f in &r.fish {
                let lag = f.lag_rad.map_or("-".to_string(), |l| format!("{l:.3}"));
                s.push_str(&format!(
                    "  {:<8} {:<10} {:<14} {:>18} {:>10}",
                    r.group.name(),
                    r.controller,
                    format!("{} (col {})", f.fish, f.column),
                    pm(&f.cot_j_m),
                    lag
                ));
                if let Some(st) = &f.station {
                    s.push_str(&format!(
                        " {:>18} {:>16} {:>11.1} {:>10.1}",
                        pm(&st.amplitude_scale),
                        format!(
                            "{:.1} +- {:.1}",
                            st.error_m.mean * 1e3,
                            st.error_m.ci95 * 1e3
                        ),
                        st.rms_error_max_m * 1e3,
                        st.wake_axial_m_s.mean * 1e3
                    ));
                }
                s.push('\n');
            }
            if let Some(fm) = &r.follower_mean_j_m {
                s.push_str(&format!(
                    "  {:<8} {:<10} {:<14} {:>18}\n",
                    r.group.name(),
                    r.controller,
                    "followers",
                    pm(fm)
                ));
            }
            s.push_str(&format!(
                "  {:<8} {:<10} {:<14} {:>18}\n",
                r.group.name(),
                r.controller,
                "group mean",
                pm(&r.group_mean_j_m)
            ));
        }
        s
    }
}

/// The self-propelled speed of a fish on a rail ([`Hold::Rail`]) in still
/// water at `freq` with the transition layer's amplitudes (scale 1), m/s:
/// its head's mean speed along x over the last [`FREE_SWIM_SETTLE`] s (whole
/// tail beats) of [`FREE_SWIM_DURATION`] s. The flume speed of a rail run
/// when `speed` is absent: the speed at which a fish holds station with
/// scale 1, if the flume and still water agree (a test checks it).
pub fn rail_speed(
    params: &FishParams,
    table: &SimTable,
    freq: f64,
    dt: f64,
) -> Result<f64, SimError> {
    let mut pilot = Pilot::new(table.clone(), dt)?;
    pilot.command(freq, 0.0)?;
    let mut w = World::new(dt)?;
    w.add_fish(params.clone(), Pose2::default())?;
    w.hold_fish_as(0, Hold::Rail)?;
    let total = (FREE_SWIM_DURATION / dt).round() as u64;
    let beat = ((1.0 / (freq * dt)).round() as u64).max(1);
    let window = ((FREE_SWIM_SETTLE / dt).round() as u64 / beat).max(1) * beat;
    let start = total.saturating_sub(window);
    let mut x0 = 0.0;
    for k in 1..=total {
        w.set_targets(0, pilot.tick())?;
        w.step()?;
        if k == start
            && let Some((p, _)) = w.fish_pose(0)
        {
            x0 = p.x;
        }
    }
    let x1 = w.fish_pose(0).map_or(x0, |(p, _)| p.x);
    Ok((x1 - x0) / (window as f64 * dt))
}

/// Fish `i`'s station keeping over the replicates `runs` (None: held).
fn station(runs: &[RunResult], i: usize) -> Option<Station> {
    let st: Vec<(f64, f64, f64, f64)> = runs.iter().filter_map(|r| r.station[i]).collect();
    (!st.is_empty()).then(|| {
        let scale: Vec<f64> = st.iter().map(|s| s.0).collect();
        let err: Vec<f64> = st.iter().map(|s| s.1).collect();
        Station {
            amplitude_scale: Estimate::of(&scale),
            amplitude_scale_per_seed: scale,
            error_m: Estimate::of(&err),
            rms_error_max_m: st.iter().map(|s| s.2).fold(0.0, f64::max),
            wake_axial_m_s: Estimate::of(&st.iter().map(|s| s.3).collect::<Vec<_>>()),
        }
    })
}

/// Runs the comparison of scenario `s` (`kind = "formation_energy"`),
/// reporting progress to `monitor` after every batch of runs (a stopped
/// monitor ends it early: the summary then covers the groups completed,
/// and is marked interrupted).
pub fn run_formation_energy(
    s: &Scenario,
    fe: &FormationEnergyScenario,
    monitor: &mut dyn Monitor,
) -> Result<RunOutput, SimError> {
    fe.validate(s.duration, s.dt)?;
    let wake = s.wake.clone().ok_or_else(|| {
        SimError::param("wake", "kind = \"formation_energy\" needs a [wake] table")
    })?;
    let table = s.load_speed_table()?;
    let (speed, measured_speed) = match (&fe.balance, fe.speed) {
        (Balance::Rail(_), None) => {
            let u = rail_speed(&s.fish, &table, fe.freq, s.dt)?;
            if !(u.is_finite() && u > 0.0) {
                return Err(SimError::param(
                    "formation_energy.speed",
                    format!(
                        "the rail's self-propelled speed at {} Hz is not positive",
                        fe.freq
                    ),
                ));
            }
            (u, true)
        }
        _ => flume_speed(s, &table, fe.speed, fe.freq, "formation_energy.speed")?,
    };
    let body = s.fish.body.total_length();
    let total = (s.duration / s.dt).round() as u64;
    let beat_steps = ((1.0 / (fe.freq * s.dt)).round() as u64).max(1);
    // The measured interval: whole beats ending at the run's end.
    let settle_raw = (fe.settle / s.dt).round() as u64;
    let beats = (total.saturating_sub(settle_raw) / beat_steps).max(1);
    let settle_step = total - beats * beat_steps;
    let setup = Setup {
        fe,
        fish: &s.fish,
        wake: &wake,
        table: &table,
        dt: s.dt,
        speed,
        total,
        settle_step,
        coupling_step: (fe.coupling_start / s.dt).round() as u64,
        beat_steps,
        seed: s.seed,
    };
    let layouts: Vec<Layout> = fe
        .groups
        .iter()
        .map(|&g| Layout::new(g, fe, body))
        .collect::<Result<_, _>>()?;
    let grid: Vec<(usize, usize, usize)> = (0..fe.groups.len())
        .flat_map(|g| {
            (0..fe.controllers.len()).flat_map(move |c| (0..fe.seeds).map(move |k| (g, c, k)))
        })
        .collect();
    let mut results: Vec<RunResult> = Vec::with_capacity(grid.len());
    let batch = (2 * rayon::current_num_threads()).max(1);
    let mut out = RunOutput::empty(None);
    let mut interrupted = false;
    for chunk in grid.chunks(batch) {
        let res: Result<Vec<RunResult>, SimError> = chunk
            .par_iter()
            .map(|&(g, c, k)| setup.run(&layouts[g], &fe.controllers[c], k))
            .collect();
        results.extend(res?);
        if monitor.tick(&out, results.len() as f64 / grid.len() as f64) == Flow::Stop {
            interrupted = true;
            break;
        }
    }
    let measured_s = (beats * beat_steps) as f64 * s.dt;
    let distance = speed * measured_s;
    let mut groups = Vec::new();
    for (g, layout) in layouts.iter().enumerate() {
        for (c, ctl) in fe.controllers.iter().enumerate() {
            let first = (g * fe.controllers.len() + c) * fe.seeds;
            let Some(runs) = results.get(first..first + fe.seeds) else {
                continue;
            };
            let n = layout.len();
            let cot: Vec<Vec<f64>> = (0..n)
                .map(|i| runs.iter().map(|r| r.positive[i] / distance).collect())
                .collect();
            let fish: Vec<FishCot> = (0..n)
                .map(|i| {
                    let lags: Vec<f64> = runs.iter().filter_map(|r| r.lag[i]).collect();
                    let lag = (!lags.is_empty()).then(|| {
                        let (sc, ss) = lags
                            .iter()
                            .fold((0.0, 0.0), |a, l| (a.0 + l.cos(), a.1 + l.sin()));
                        ss.atan2(sc)
                    });
                    let learned: Vec<f64> = runs.iter().filter_map(|r| r.learned[i]).collect();
                    FishCot {
                        fish: i,
                        column: layout.column[i],
                        cot_j_m: Estimate::of(&cot[i]),
                        net_cot_j_m: Estimate::of(
                            &runs.iter().map(|r| r.net[i] / distance).collect::<Vec<_>>(),
                        ),
                        cot_per_seed: cot[i].clone(),
                        lag_rad: lag,
                        learned_lag_rad: (!learned.is_empty()).then_some(learned),
                        station: station(runs, i),
                    }
                })
                .collect();
            let mean_over = |pick: &dyn Fn(usize) -> bool| -> Option<Estimate> {
                let idx: Vec<usize> = (0..n).filter(|&i| pick(i)).collect();
                (!idx.is_empty()).then(|| {
                    let per_seed: Vec<f64> = (0..fe.seeds)
                        .map(|k| idx.iter().map(|&i| cot[i][k]).sum::<f64>() / idx.len() as f64)
                        .collect();
                    Estimate::of(&per_seed)
                })
            };
            groups.push(GroupCot {
                group: fe.groups[g],
                controller: ctl.name().to_string(),
                settings: *ctl,
                group_mean_j_m: mean_over(&|_| true).unwrap_or(Estimate {
                    mean: f64::NAN,
                    ci95: f64::NAN,
                }),
                follower_mean_j_m: mean_over(&|i| layout.column[i] > 0),
                fish,
            });
        }
    }
    out.summary = Summary {
        kind: "formation_energy".into(),
        seed: s.seed,
        sim_time_s: results.len() as f64 * s.duration
            + if measured_speed {
                FREE_SWIM_DURATION
            } else {
                0.0
            },
        steps: results.len() as u64 * total,
        interrupted,
        formation_energy: Some(FormationEnergySummary {
            freq_hz: fe.freq,
            flume_speed_m_s: speed,
            flume_speed_measured: measured_speed,
            body_length_m: body,
            column_spacing_m: fe.column_spacing * body,
            lateral_spacing_m: fe.lateral_spacing,
            seeds: fe.seeds,
            balance: fe.balance,
            measured_s,
            results: groups,
        }),
        ..Summary::default()
    };
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_keys_of_a_controller_are_errors() {
        #[derive(Deserialize)]
        struct T {
            #[allow(dead_code)]
            c: Controller,
        }
        for text in [
            "[c]\nkind = \"antiphase\"\ngain = 1.0\n",
            "[c]\nkind = \"model\"\nintercept_rad = 0.0\nslope_rad_per_m = 1.0\ngain = 1.0\n",
            "[c]\nkind = \"hunting\"\n",
        ] {
            assert!(toml::from_str::<T>(text).is_err(), "{text}");
        }
        let t: T = toml::from_str("[c]\nkind = \"antiphase\"\n").unwrap();
        assert_eq!(t.c, Controller::Antiphase {});
    }

    #[test]
    fn t_quantiles_and_intervals() {
        assert!((t_975(1) - 12.706).abs() < 1e-9);
        assert!((t_975(30) - 2.042).abs() < 1e-9);
        // The expansion continues the table smoothly.
        assert!((t_975(31) - 2.040).abs() < 2e-3, "{}", t_975(31));
        assert!((t_975(63) - 1.998).abs() < 2e-3, "{}", t_975(63));
        let e = Estimate::of(&[1.0, 2.0, 3.0]);
        assert!((e.mean - 2.0).abs() < 1e-12);
        assert!((e.ci95 - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert!(Estimate::of(&[1.0]).ci95.is_nan());
    }

    #[test]
    fn the_diamond_wake_graph_listens_ahead() {
        let fe = FormationEnergyScenario::default();
        let l = Layout::new(Group::Diamond, &fe, 0.4).unwrap();
        assert_eq!(
            l.wake,
            vec![
                vec![1],
                vec![0],
                vec![0],
                vec![0, 1],
                vec![1],
                vec![2, 3],
                vec![3, 4]
            ]
        );
        assert_eq!(l.column, vec![0, 0, 1, 1, 1, 2, 2]);
        assert!((l.behind[5] - 2.0 * 1.4 * 0.4).abs() < 1e-12);
        // Left (smaller lateral) is +y, heading +x.
        assert!(l.poses[0].y > l.poses[1].y);
        let p = Layout::new(Group::Pair, &fe, 0.4).unwrap();
        assert_eq!(p.wake, vec![vec![], vec![0]]);
        assert!((p.poses[1].x + 0.56).abs() < 1e-12);
    }

    #[test]
    fn bad_values_are_errors() {
        let ok = FormationEnergyScenario::default();
        ok.validate(16.0, 1e-3).unwrap();
        let seeking = Controller::Seeking {
            intercept_rad: 0.0,
            slope_rad_per_m: 37.0,
            pattern: Pattern::Ahead,
            gain: 1.0,
            dither_rad: 0.3,
            dither_period: 8.0,
            highpass: 0.5,
            slot_beats: 5,
            skip_beats: 2,
            start: 2.0,
        };
        let mut with_seek = ok.clone();
        with_seek.controllers.push(seeking);
        with_seek.validate(16.0, 1e-3).unwrap();
        let bad_seek = |f: &dyn Fn(&mut Controller)| {
            let mut c = seeking;
            f(&mut c);
            FormationEnergyScenario {
                controllers: vec![c],
                ..ok.clone()
            }
        };
        for p in [
            FormationEnergyScenario {
                seeds: 1,
                ..ok.clone()
            },
            FormationEnergyScenario {
                groups: vec![Group::Pair, Group::Pair],
                ..ok.clone()
            },
            FormationEnergyScenario {
                groups: vec![],
                ..ok.clone()
            },
            FormationEnergyScenario {
                controllers: vec![],
                ..ok.clone()
            },
            FormationEnergyScenario {
                column_spacing: 0.9,
                ..ok.clone()
            },
            FormationEnergyScenario {
                lateral_spacing: 0.1,
                ..ok.clone()
            },
            FormationEnergyScenario {
                freq: f64::NAN,
                ..ok.clone()
            },
            FormationEnergyScenario {
                settle: 16.0,
                ..ok.clone()
            },
            FormationEnergyScenario {
                coupling_start: 10.0,
                ..ok.clone()
            },
            FormationEnergyScenario {
                diamond: vec![2, 2],
                ..ok.clone()
            },
            FormationEnergyScenario {
                speed: Some(0.0),
                ..ok.clone()
            },
            FormationEnergyScenario {
                controllers: vec![Controller::Model {
                    intercept_rad: f64::INFINITY,
                    slope_rad_per_m: 1.0,
                    pattern: Pattern::Front,
                }],
                ..ok.clone()
            },
            bad_seek(&|c| {
                if let Controller::Seeking { gain, .. } = c {
                    *gain = -1.0;
                }
            }),
            bad_seek(&|c| {
                if let Controller::Seeking { highpass, .. } = c {
                    *highpass = 5.0;
                }
            }),
            bad_seek(&|c| {
                if let Controller::Seeking { dither_period, .. } = c {
                    *dither_period = 0.5;
                }
            }),
            bad_seek(&|c| {
                if let Controller::Seeking { start, .. } = c {
                    *start = 0.5;
                }
            }),
            bad_seek(&|c| {
                if let Controller::Seeking { skip_beats, .. } = c {
                    *skip_beats = 5;
                }
            }),
            bad_seek(&|c| {
                if let Controller::Seeking { slot_beats, .. } = c {
                    *slot_beats = 0;
                }
            }),
        ] {
            assert!(
                matches!(p.validate(16.0, 1e-3), Err(SimError::Parameter { .. })),
                "{p:?}"
            );
        }
    }
}
