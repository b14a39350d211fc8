//! The simulated fish's electronics: every fish runs `shoal-fish`'s
//! [`FishController`], the complete on-board program of the real robot
//! (CPG, transition layer, formation coupling, link session, safe state),
//! and talks over one node of the scenario's radio.
//!
//! * [`BoardParams`] (`[board]` of a scenario): the control period. By
//!   default it is the physics step dt, so the CPG steps once per physics
//!   step and its output is the servo target of the next step (the
//!   calibration of `docs/sim-calibration.md`); `control_period = 0.02` is
//!   the thesis robot's 50 Hz loop, whose targets the servos hold for 20 ms.
//! * [`RadioParams`] (`[radio]`): the command radio between the host and the
//!   fish (default 115200 baud, no latency, no loss; docs/sim2d.md, "Radio").
//! * [`Pilot`]: a controller commanded on board through its pilot API
//!   (`command_gait` / `command_stop`), without a radio, for measurements
//!   that need none (`measure`, `tune`).
//!
//! The fish's link addresses are 1..=n (fish index + 1); the host is
//! address 0 on radio node 0.

use serde::{Deserialize, Serialize};
use shoal_cpg::SpeedTable;
use shoal_fish::{FishConfig, FishController};
use shoal_link::radio::RadioConfig;
use shoal_link::{AckResult, MAX_WIRE, Mode};

use crate::error::SimError;
use crate::params::non_negative;

/// Capacity of the speed table every simulated fish loads (rows): 64, so any
/// table `shoal tune` or a scenario file gives fits.
pub const TABLE_ROWS: usize = 64;

/// Most neighbours of a fish in a formation (the diamond of section 4.2.1
/// has at most 3; the capacity leaves room).
pub const MAX_NEIGHBOURS: usize = 6;

/// The speed table of a simulated fish.
pub type SimTable = SpeedTable<f64, TABLE_ROWS>;

/// The on-board program of a simulated fish: shoal-fish in `f64`.
pub type Controller = FishController<f64, TABLE_ROWS, MAX_NEIGHBOURS>;

/// Link address of the host (radio node 0).
pub const HOST_ID: u8 = 0;

/// The speed table the simulated fish load by default: the table `shoal
/// tune` produced on this simulator (APSO, section 3.2), shipped in
/// `crates/sim2d/data/speed_table_sim.toml` (a copy is
/// `scenarios/speed_table_sim.toml`; a test keeps them equal).
pub const DEFAULT_SPEED_TABLE_TOML: &str = include_str!("../data/speed_table_sim.toml");

/// The shipped simulator-tuned speed table ([`DEFAULT_SPEED_TABLE_TOML`]).
pub fn default_speed_table() -> Result<SimTable, SimError> {
    Ok(SpeedTable::from_toml_str(DEFAULT_SPEED_TABLE_TOML)?)
}

/// The seed of a scenario's radio streams, from its master seed.
pub fn radio_seed(seed: u64) -> u64 {
    crate::camera::splitmix64(seed ^ 0xF0F0_5EED)
}

/// A time step in whole microseconds (the boards' clock): `dt` must be one
/// within 1 ns.
pub fn whole_us(name: &str, dt: f64) -> Result<u32, SimError> {
    let us = (dt * 1e6).round();
    if !(dt.is_finite() && us >= 1.0 && us <= u32::MAX as f64 && (dt * 1e6 - us).abs() < 1e-3) {
        return Err(SimError::param(
            name,
            format!("must be a whole number of microseconds (the boards' clock), got {dt} s"),
        ));
    }
    Ok(us as u32)
}

/// The `[board]` table of a scenario: settings of every fish's on-board
/// controller.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BoardParams {
    /// Control period of the on-board loop, s: one CPG step per period (the
    /// thesis robot: 0.02 s, 50 Hz), the servo targets held in between.
    /// Absent: the physics step `dt` (the calibrated setting). A whole
    /// number of microseconds in [dt, 1] s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub control_period: Option<f64>,
}

impl BoardParams {
    /// Checks the control period against the physics step `dt`.
    pub fn validate(&self, dt: f64) -> Result<(), SimError> {
        self.period_us(dt).map(|_| ())
    }

    /// The control period in µs (the physics step when absent).
    pub fn period_us(&self, dt: f64) -> Result<u32, SimError> {
        let Some(p) = self.control_period else {
            return whole_us("dt", dt);
        };
        let us = whole_us("board.control_period", p)?;
        if p < dt - 1e-12 || p > 1.0 {
            return Err(SimError::param(
                "board.control_period",
                format!("must be in [dt = {dt} s, 1 s], got {p} s"),
            ));
        }
        Ok(us)
    }
}

/// The `[radio]` table of a scenario: the command radio between the host
/// and the fish (one shared channel, 8N1; `shoal_link::radio::SimRadio`).
/// The formation scenario sets its radio in `[formation]` (`baud`,
/// `delay`, `loss`, `bit_error_rate`) instead: there the same channel also
/// carries the fish's PHASE broadcasts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RadioParams {
    /// Baud rate (8N1: 10 bit times per byte), 300..=10000000.
    pub baud: u32,
    /// Latency after a frame's last byte, s, in [0, 1].
    pub latency: f64,
    /// Probability that a frame is lost for a receiver, [0, 1).
    pub loss: f64,
    /// Probability that a bit is flipped on the air, [0, 0.1].
    pub bit_error_rate: f64,
}

impl Default for RadioParams {
    fn default() -> Self {
        Self {
            baud: 115_200,
            latency: 0.0,
            loss: 0.0,
            bit_error_rate: 0.0,
        }
    }
}

impl RadioParams {
    /// Checks the values, naming them `baud`, `latency`, `loss`, `ber` in
    /// errors.
    pub fn validate_named(
        &self,
        baud: &str,
        latency: &str,
        loss: &str,
        ber: &str,
    ) -> Result<(), SimError> {
        if self.baud < 300 || self.baud > 10_000_000 {
            return Err(SimError::param(baud, "must be in 300..=10000000"));
        }
        non_negative(latency, self.latency)?;
        if self.latency > 1.0 {
            return Err(SimError::param(latency, "must be at most 1 s"));
        }
        if !(self.loss >= 0.0 && self.loss < 1.0) {
            return Err(SimError::param(loss, "must be in [0, 1)"));
        }
        if !(0.0..=0.1).contains(&self.bit_error_rate) {
            return Err(SimError::param(ber, "must be in [0, 0.1]"));
        }
        Ok(())
    }

    /// Checks the values of a `[radio]` table.
    pub fn validate(&self) -> Result<(), SimError> {
        self.validate_named(
            "radio.baud",
            "radio.latency",
            "radio.loss",
            "radio.bit_error_rate",
        )
    }

    /// The radio's configuration (one shared channel), seeded.
    pub fn config(&self, seed: u64) -> RadioConfig {
        let mut cfg = RadioConfig::new(self.baud.max(1), seed);
        cfg.latency_ns = (self.latency * 1e9).round() as u64;
        cfg.loss = self.loss;
        cfg.bit_error_rate = self.bit_error_rate;
        cfg.shared_medium = true;
        cfg
    }
}

/// The configuration of fish `index` (link address `index + 1`, host 0) with
/// control period `period_us`: FEEDBACK off (the host sees only the camera),
/// no PHASE broadcasts, the thesis's 1 s heartbeats and 4.5 s link time-out,
/// safe state stop, epoch 0 (deterministic).
pub fn fish_config(index: usize, period_us: u32) -> Result<FishConfig<f64>, SimError> {
    let id = u8::try_from(index + 1)
        .ok()
        .filter(|&id| id < shoal_link::BROADCAST)
        .ok_or_else(|| SimError::param("fish", format!("fish {index}: at most 254 fish")))?;
    let mut c = FishConfig::new(id);
    c.host = HOST_ID;
    c.control_period_us = period_us;
    c.feedback_period_us = 0;
    c.phase_period_us = 0;
    c.phase_offset_us = 0;
    Ok(c)
}

/// A fish's controller commanded on board through shoal-fish's pilot API
/// (`command_gait`, `command_stop`) instead of the radio: one tick per
/// physics step, for measurements that need no radio (`measure::measure`,
/// `tune`). The controller steps its CPG at the physics step.
#[derive(Debug, Clone)]
pub struct Pilot {
    ctl: Controller,
    dt_us: u64,
    now_us: u64,
    tx: Vec<u8>,
}

impl Pilot {
    /// A fish at rest under `table`, ticked every `dt` seconds (a whole
    /// number of microseconds).
    pub fn new(table: SimTable, dt: f64) -> Result<Self, SimError> {
        let dt_us = whole_us("dt", dt)?;
        let ctl = Controller::new(fish_config(0, dt_us)?, table)?;
        Ok(Self {
            ctl,
            dt_us: u64::from(dt_us),
            now_us: 0,
            tx: vec![0; shoal_fish::OUTBOX * MAX_WIRE],
        })
    }

    /// Commands (nu, X) as a SET_GAIT would (nu = 0: STOP). Values the
    /// transition layer rejects (outside the table, |X| > 1 rad) are an error.
    pub fn command(&mut self, nu: f64, x: f64) -> Result<(), SimError> {
        let r = if nu == 0.0 {
            self.ctl.command_stop()
        } else {
            self.ctl.command_gait(nu, x)
        };
        if r == AckResult::Accepted {
            Ok(())
        } else {
            let (lo, hi) = self.ctl.layer().table().range();
            Err(SimError::param(
                "command",
                format!("nu = {nu} Hz, X = {x} rad rejected (table {lo}..{hi} Hz, |X| <= 1 rad)"),
            ))
        }
    }

    /// One control tick at the current time; returns the servo targets for
    /// the next physics step, then advances the clock by dt.
    pub fn tick(&mut self) -> [f64; 3] {
        // Heartbeats are produced (nobody listens); the buffer keeps the
        // controller's queue empty.
        let out = self.ctl.tick(self.now_us, &[], &mut self.tx);
        self.now_us += self.dt_us;
        out.angles
    }

    /// The controller.
    pub fn controller(&self) -> &Controller {
        &self.ctl
    }
}

/// The (nu, X) command a controller has in force: (0, 0) when it does not
/// swim (idle after boot or STOP, or stopped in its safe state).
pub fn command_in_force(c: &Controller) -> (f64, f64) {
    let s = c.status();
    let stopped = match s.mode {
        Mode::Idle => true,
        Mode::Safe => matches!(c.config().safe, shoal_fish::SafeAction::Stop),
        _ => false,
    };
    if stopped {
        (0.0, 0.0)
    } else {
        (s.cmd_nu, s.cmd_x)
    }
}
