//! The formation scenario's settings (`[formation]` of a scenario file,
//! section 4.3): the diamond, the common command, the coupling, the radio
//! (bits, rate, delay, loss, TDMA slots) and the steering, with their
//! validation against the tank, the board and the camera. The runner is
//! [`crate::formation_run`].

use serde::{Deserialize, Serialize};
use shoal_formation::Formation;
use shoal_link::radio::RadioConfig;

use crate::board::{BoardParams, RadioParams, whole_us};
use crate::error::SimError;
use crate::fleet::{Rounds, ack_bytes, phase_bytes, set_gait_bytes, worst_case_load};
use crate::params::{non_negative, positive};
use crate::world::{Pose2, TankParams};

/// Length of the body behind the joint-1 point (links and fin), m, and of
/// the head ahead of it, for the default robot (section 2.1).
const TAIL_M: f64 = 0.24;
pub(crate) const NOSE_M: f64 = 0.16;
/// Free water between the tank's near wall and the rearmost tail at the start, m.
const START_MARGIN_M: f64 = 0.2;
/// Half-width a fish needs laterally (pectoral fins, tail beat), m.
const HALF_WIDTH_M: f64 = 0.15;

/// How a fish turns the last PHASE frame of a neighbour into an estimate of
/// its current phase: the scenario's names for shoal-fish's
/// `Estimator` (cf. `shoal_formation::channel::Receiver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// The received value as is (zero-order hold): `Estimator::Hold`.
    Hold,
    /// Dead reckoning at the received nu from the arrival time (the delay is
    /// not compensated): `Estimator::DeadReckon { latency_us: 0 }`.
    Arrival,
    /// Dead reckoning at the received nu from the sampling time: arrival
    /// minus the known air time of the frame and the radio latency (the TDMA
    /// schedule makes both constant): `Estimator::DeadReckon { latency_us:
    /// air + delay }`.
    #[default]
    Sample,
}

/// The `[formation]` table of a scenario (section 4.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FormationScenario {
    /// Column lengths of the diamond, front first (`Formation::diamond`;
    /// consecutive lengths differ by an odd number), e.g. [2, 3, 2].
    pub diamond: Vec<usize>,
    /// Distance between consecutive columns (joint 1 to joint 1), m.
    pub column_spacing: f64,
    /// Distance between adjacent fish of a column, m (two lattice half-steps).
    pub lateral_spacing: f64,
    /// Common CPG frequency nu, Hz (omega = 2 pi nu).
    pub freq: f64,
    /// Coupling gain gamma, 1/s (1.5 in Fig. 4.6).
    pub gamma: f64,
    /// Whether the fish are coupled at all (false: the control run).
    pub coupling: bool,
    /// Time the coupling is switched on, s (2 s in Fig. 4.6).
    pub coupling_start: f64,
    /// First-joint phases at t = 0, rad, one per fish in label order;
    /// uniform in [0, 2 pi) from the seed when absent.
    pub initial_phases: Option<Vec<f64>>,
    /// PHASE broadcasts per fish per second, Hz.
    pub rate: f64,
    /// Baud rate (8N1) of the radio, the one channel of the host's commands
    /// and the fish's PHASE frames.
    pub baud: u32,
    /// Radio latency after a frame's last byte, s.
    pub delay: f64,
    /// Bits of a turn the phase is quantized to before it is sent (1..=16;
    /// 16 is the full resolution of the protocol's PHASE message).
    pub bits: u32,
    /// Probability that a frame is lost for a receiver, [0, 1).
    pub loss: f64,
    /// Probability that a bit is flipped on the air, [0, 0.1].
    pub bit_error_rate: f64,
    /// The receivers' phase estimate.
    pub estimator: Estimator,
    /// Tolerance of `sync_time`, rad.
    pub tolerance: f64,
    /// Heading controller gain (X per rad of bearing error).
    pub steer_gain: f64,
    /// Largest offset X the heading controller commands, rad.
    pub max_offset: f64,
    /// Distance ahead of the fish of its steering point, m.
    pub lookahead: f64,
    /// The run ends when a nose is this close to the far wall, m.
    pub wall_margin: f64,
}

impl Default for FormationScenario {
    fn default() -> Self {
        Self {
            diamond: vec![2, 3, 2],
            column_spacing: 0.5,
            lateral_spacing: 0.5,
            freq: 1.0,
            gamma: 1.5,
            coupling: true,
            coupling_start: 2.0,
            initial_phases: None,
            rate: 5.0,
            baud: 115_200,
            delay: 0.02,
            bits: 16,
            loss: 0.0,
            bit_error_rate: 0.0,
            estimator: Estimator::Sample,
            tolerance: 0.1,
            steer_gain: 1.0,
            max_offset: 0.3,
            lookahead: 0.5,
            wall_margin: 0.3,
        }
    }
}

/// Air time of one frame of `bytes` bytes, ns.
fn air_ns(cfg: &RadioConfig, bytes: usize) -> u64 {
    bytes as u64 * cfg.byte_ns()
}

/// The TDMA schedule of the PHASE broadcasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tdma {
    /// Broadcast period 1 / rate, µs.
    pub period_us: u32,
    /// A fish's slot: one PHASE frame's air time rounded up to whole control
    /// periods, µs.
    pub slot_us: u32,
    /// Start of the round in the period, µs: the rounds sit at the end of
    /// each period (fish i at `start_us + i * slot_us`), so that the
    /// heartbeats every fish and the host send on whole seconds fall
    /// between rounds when the period divides 1 s.
    pub start_us: u32,
    /// The rounds, as the host's transmitter sees them (with one physics
    /// step of margin for the ticks' quantization).
    pub rounds: Rounds,
}
impl FormationScenario {
    /// The default tank of the formation scenario: a 10 m x 2 m flume, the
    /// thesis tank's width (section 6.1.1) but long enough for 20 s of
    /// swimming at 1 Hz (the 3 m tank leaves ~1.4 m of free water in front
    /// of a 3-column diamond, ~5 s at 30 cm/s; docs/sim2d.md).
    pub fn default_tank() -> TankParams {
        TankParams {
            length: 10.0,
            width: 2.0,
            wall: 0.05,
        }
    }

    /// The diamond formation.
    pub fn formation(&self) -> Result<Formation, SimError> {
        Formation::diamond(&self.diamond).map_err(|e| SimError::param("diamond", e))
    }

    /// The radio of the formation (one shared channel).
    pub fn radio(&self) -> RadioParams {
        RadioParams {
            baud: self.baud,
            latency: self.delay,
            loss: self.loss,
            bit_error_rate: self.bit_error_rate,
        }
    }

    /// The TDMA schedule for `n` fish at physics step `dt` and control
    /// period `period_us`.
    pub fn tdma(&self, n: usize, dt: f64, period_us: u32) -> Result<Tdma, SimError> {
        let cfg = self.radio().config(0);
        let dt_us = whole_us("dt", dt)?;
        let p_us = ((1e6 / self.rate).round() as u32).max(1);
        let slot_us = (air_ns(&cfg, phase_bytes()).div_ceil(1000) as u32)
            .div_ceil(period_us)
            .saturating_mul(period_us);
        let round_us = (n as u32).saturating_mul(slot_us);
        if round_us >= p_us {
            return Err(SimError::param(
                "rate",
                format!(
                    "{n} fish x {:.1} ms of air time per PHASE frame at {} baud do not fit in {:.1} ms",
                    slot_us as f64 * 1e-3,
                    self.baud,
                    p_us as f64 * 1e-3
                ),
            ));
        }
        // Whole control periods, so that a fish broadcasts right after a
        // CPG step.
        let start_us = (p_us - round_us) / period_us * period_us;
        Ok(Tdma {
            period_us: p_us,
            slot_us,
            start_us,
            rounds: Rounds {
                period_ns: u64::from(p_us) * 1000,
                start_ns: u64::from(start_us) * 1000,
                len_ns: (u64::from(round_us) + u64::from(dt_us)) * 1000,
            },
        })
    }

    /// The estimator of shoal-fish for this scenario's `estimator` (the
    /// known delay of `sample`: one PHASE frame's air time and the latency).
    pub fn fish_estimator(&self) -> shoal_fish::Estimator {
        let cfg = self.radio().config(0);
        match self.estimator {
            Estimator::Hold => shoal_fish::Estimator::Hold,
            Estimator::Arrival => shoal_fish::Estimator::DeadReckon { latency_us: 0 },
            Estimator::Sample => shoal_fish::Estimator::DeadReckon {
                latency_us: ((cfg.latency_ns + air_ns(&cfg, phase_bytes())) as f64 / 1000.0).round()
                    as u32,
            },
        }
    }

    /// Start poses (joint-1 points, heading +x) in label order, and each
    /// fish's lane y.
    pub fn start_poses(&self, tank: &TankParams) -> Result<Vec<Pose2>, SimError> {
        let f = self.formation()?;
        let cols = f.columns() as f64;
        let x_front = START_MARGIN_M + TAIL_M + (cols - 1.0) * self.column_spacing;
        Ok(f.positions()
            .iter()
            .map(|p| Pose2 {
                x: x_front - p.column as f64 * self.column_spacing,
                y: tank.width / 2.0 - p.lateral as f64 * self.lateral_spacing / 2.0,
                heading: 0.0,
            })
            .collect())
    }

    /// Checks every value against the run's `duration`, step `dt`, board,
    /// camera period and tank.
    pub fn validate(
        &self,
        duration: f64,
        dt: f64,
        board: &BoardParams,
        camera_period: f64,
        tank: &TankParams,
    ) -> Result<(), SimError> {
        let f = self.formation()?;
        let n = f.len();
        if !(2..=14).contains(&n) {
            return Err(SimError::param(
                "diamond",
                format!("needs 2..=14 fish, got {n}"),
            ));
        }
        positive("column_spacing", self.column_spacing)?;
        if self.column_spacing < NOSE_M + TAIL_M {
            return Err(SimError::param(
                "column_spacing",
                format!(
                    "must be at least one body length, {} m (the fish would overlap)",
                    NOSE_M + TAIL_M
                ),
            ));
        }
        positive("lateral_spacing", self.lateral_spacing)?;
        if self.lateral_spacing < 2.0 * HALF_WIDTH_M {
            return Err(SimError::param(
                "lateral_spacing",
                format!("must be at least {} m", 2.0 * HALF_WIDTH_M),
            ));
        }
        if !self.freq.is_finite() || !(0.5..=3.0).contains(&self.freq) {
            return Err(SimError::param(
                "freq",
                format!("must be in [0.5, 3.0] Hz, got {}", self.freq),
            ));
        }
        positive("gamma", self.gamma)?;
        if self.gamma > 20.0 {
            return Err(SimError::param("gamma", "must be at most 20 /s"));
        }
        non_negative("coupling_start", self.coupling_start)?;
        if self.coupling_start > duration {
            return Err(SimError::param(
                "coupling_start",
                format!("must be at most the duration ({duration} s)"),
            ));
        }
        if let Some(p) = &self.initial_phases {
            if p.len() != n {
                return Err(SimError::param(
                    "initial_phases",
                    format!("needs one phase per fish ({n}), got {}", p.len()),
                ));
            }
            if p.iter().any(|x| !x.is_finite()) {
                return Err(SimError::param("initial_phases", "must be finite"));
            }
        }
        positive("rate", self.rate)?;
        if self.rate > 100.0 {
            return Err(SimError::param("rate", "must be at most 100 Hz"));
        }
        self.radio()
            .validate_named("baud", "delay", "loss", "bit_error_rate")?;
        if !(1..=16).contains(&self.bits) {
            return Err(SimError::param(
                "bits",
                format!(
                    "must be in 1..=16 (the PHASE message carries 16 bits), got {}",
                    self.bits
                ),
            ));
        }
        positive("tolerance", self.tolerance)?;
        positive("steer_gain", self.steer_gain)?;
        if !(self.max_offset > 0.0 && self.max_offset <= 1.0) {
            return Err(SimError::param("max_offset", "must be in (0, 1] rad"));
        }
        positive("lookahead", self.lookahead)?;
        positive("wall_margin", self.wall_margin)?;
        // The broadcast period holds whole control periods, the TDMA round
        // fits in it, the host finds room for a command and its ACK between
        // two rounds, and the channel carries the worst case (every fish
        // commanded every camera frame, heartbeats, PHASE).
        let period_us = board.period_us(dt)?;
        if 1e6 / self.rate < period_us as f64 {
            return Err(SimError::param(
                "rate",
                format!(
                    "the PHASE period 1/rate must be at least the board's control period ({} ms)",
                    period_us as f64 * 1e-3
                ),
            ));
        }
        let tdma = self.tdma(n, dt, period_us)?;
        let cfg = self.radio().config(0);
        let cmd = air_ns(&cfg, set_gait_bytes());
        let reply = 2 * u64::from(whole_us("dt", dt)?) * 1000 + air_ns(&cfg, ack_bytes());
        let p_ns = tdma.rounds.period_ns;
        let step = (p_ns / 1000).max(1);
        let fits = (0..1000).any(|k| {
            let s = k * step;
            tdma.rounds.clear(s, cmd) && tdma.rounds.clear(s + cmd + cfg.latency_ns, reply)
        });
        if !fits {
            return Err(SimError::param(
                "rate",
                format!(
                    "at {} baud the host cannot place a command and its ACK between the PHASE rounds of {n} fish",
                    self.baud
                ),
            ));
        }
        let load = worst_case_load(self.baud, n, camera_period, self.rate)?;
        if load > 1.0 {
            return Err(SimError::param(
                "baud",
                format!(
                    "{} baud cannot carry {n} fish: commands every camera frame, PHASE at {} Hz and heartbeats need {:.0} % of it",
                    self.baud,
                    self.rate,
                    load * 100.0
                ),
            ));
        }
        // The formation must fit in the tank with water ahead of it.
        let max_lat = f
            .positions()
            .iter()
            .map(|p| p.lateral.unsigned_abs())
            .max()
            .unwrap_or(0) as f64;
        if max_lat * self.lateral_spacing / 2.0 + HALF_WIDTH_M > tank.width / 2.0 {
            return Err(SimError::param(
                "lateral_spacing",
                format!(
                    "the diamond is {:.2} m wide and does not fit in the {} m tank",
                    max_lat * self.lateral_spacing + 2.0 * HALF_WIDTH_M,
                    tank.width
                ),
            ));
        }
        let front = self
            .start_poses(tank)?
            .iter()
            .map(|p| p.x)
            .fold(f64::NEG_INFINITY, f64::max);
        if front + NOSE_M + self.wall_margin + 0.5 > tank.length {
            return Err(SimError::param(
                "column_spacing",
                format!(
                    "the diamond is {:.2} m long and leaves less than 0.5 m of water in the {} m tank",
                    front + NOSE_M - START_MARGIN_M,
                    tank.length
                ),
            ));
        }
        Ok(())
    }
}
