//! The `formation` scenario (thesis chapter 4, section 4.3): fish in a
//! diamond formation swim forward in the tank while their CPGs are coupled
//! by shoal-formation's antiphase law through a simulated radio.
//!
//! * **Formation.** `shoal_formation::Formation::diamond(&diamond)` gives
//!   the lattice positions (column c, front = 0; lateral l in half-steps,
//!   left = smaller l) and the neighbour graph of section 4.2.1 (the
//!   adjacent fish of the same column and the front-left fish). Fish i
//!   starts with its joint-1 point at x = x_front - c * `column_spacing`,
//!   y = W/2 - l * `lateral_spacing` / 2, heading +x.
//! * **CPGs.** Every fish runs its own `shoal-cpg` `LinearCpg` behind the
//!   transition layer ([`crate::cpg_gait::CpgGait`]) at the common command
//!   (`freq`, X). From `coupling_start` on, the correction
//!   `shoal_formation::PhaseLaw::coupling(phi_i1, estimates)` =
//!   gamma * sum_j sin(phi_i1 - phi_j1) is added to joint 1's desired phase
//!   velocity exactly as `shoal_formation::cpg::simulate_coupled_cpgs`
//!   does (eq. 4.9, held over each step).
//! * **Radio.** Neighbour phases reach a fish only through
//!   `shoal_link::radio::SimRadio`: each fish broadcasts a PHASE frame
//!   (`shoal_link::Packet`, COBS + CRC) `rate` times per second in its own
//!   TDMA slot, its phase first quantized to `bits` bits of a turn (16 = the
//!   protocol's `Phase16`); the frame carries nu in the protocol's 0.02 Hz
//!   steps. Receivers decode with `shoal_link::Decoder` and dead-reckon the
//!   neighbour's phase at the received nu ([`Estimator`]).
//! * **Host.** Only camera poses are used: every frame, each fish gets the
//!   offset X that steers it to a point `lookahead` ahead on its lane
//!   (`camera::steer_to` on the poses averaged over the last beat period,
//!   clipped to `max_offset`). The frequency is never
//!   changed (it is the common omega of the law). The run ends early, with a
//!   `far_wall` event, when the camera sees a nose within `wall_margin` of
//!   the far wall.
//!
//! See `docs/sim2d.md`, "Formation scenario", for the decisions and results.

use serde::{Deserialize, Serialize};
use shoal_cpg::{SpeedTable, TransitionLayer};
use shoal_formation::channel::quantize as quantize_bits;
use shoal_formation::cpg::{CoupledCpgParams, simulate_coupled_cpgs};
use shoal_formation::math::{antiphase_error, wrap_2pi};
use shoal_formation::{Formation, PhaseLaw};
use shoal_link::radio::{RadioConfig, SimRadio};
use shoal_link::{BROADCAST, Decoder, FreqCoarse, MAX_WIRE, Message, Packet, Phase, Phase16};

use crate::camera::{Camera, Observation, steer_to, stream};
use crate::cpg_gait::CpgGait;
use crate::error::SimError;
use crate::params::{non_negative, positive};
use crate::run::{Event, Monitor, RunOutput, Summary, frame};
use crate::scenario::Scenario;
use crate::world::{Pose2, TankParams, World};

/// Length of the body behind the joint-1 point (links and fin), m, and of
/// the head ahead of it, for the default robot (section 2.1).
const TAIL_M: f64 = 0.24;
const NOSE_M: f64 = 0.16;
/// Free water between the tank's near wall and the rearmost tail at the start, m.
const START_MARGIN_M: f64 = 0.2;
/// Half-width a fish needs laterally (pectoral fins, tail beat), m.
const HALF_WIDTH_M: f64 = 0.15;

/// How a fish turns the last PHASE frame of a neighbour into an estimate of
/// its current phase (cf. `shoal_formation::channel::Receiver`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Estimator {
    /// The received value as is (zero-order hold).
    Hold,
    /// Dead reckoning at the received nu from the arrival time (the delay is
    /// not compensated).
    Arrival,
    /// Dead reckoning at the received nu from the sampling time: arrival
    /// minus the known air time of the frame and the radio latency (the TDMA
    /// schedule makes both constant).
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
    /// Radio baud rate (8N1).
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
            baud: 9600,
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

/// Length of an encoded PHASE frame (constant: COBS adds one byte to a
/// frame this short whatever its content).
fn phase_frame_len() -> usize {
    let p = Packet::new(0, 0, BROADCAST, Message::Phase(Phase::default()));
    let mut buf = [0u8; MAX_WIRE];
    p.encode(&mut buf).unwrap_or(MAX_WIRE)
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

    fn radio_config(&self, seed: u64) -> RadioConfig {
        let mut cfg = RadioConfig::new(self.baud.max(1), seed);
        cfg.latency_ns = (self.delay * 1e9).round() as u64;
        cfg.loss = self.loss;
        cfg.bit_error_rate = self.bit_error_rate;
        cfg.shared_medium = true;
        cfg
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

    /// Checks every value against the run's `duration`, step `dt` and tank.
    pub fn validate(&self, duration: f64, dt: f64, tank: &TankParams) -> Result<(), SimError> {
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
        if self.baud < 300 || self.baud > 10_000_000 {
            return Err(SimError::param("baud", "must be in 300..=10000000"));
        }
        non_negative("delay", self.delay)?;
        if self.delay > 1.0 {
            return Err(SimError::param("delay", "must be at most 1 s"));
        }
        if !(1..=16).contains(&self.bits) {
            return Err(SimError::param(
                "bits",
                format!(
                    "must be in 1..=16 (the PHASE message carries 16 bits), got {}",
                    self.bits
                ),
            ));
        }
        if !(self.loss >= 0.0 && self.loss < 1.0) {
            return Err(SimError::param("loss", "must be in [0, 1)"));
        }
        if !(0.0..=0.1).contains(&self.bit_error_rate) {
            return Err(SimError::param("bit_error_rate", "must be in [0, 0.1]"));
        }
        positive("tolerance", self.tolerance)?;
        positive("steer_gain", self.steer_gain)?;
        if !(self.max_offset > 0.0 && self.max_offset <= 1.0) {
            return Err(SimError::param("max_offset", "must be in (0, 1] rad"));
        }
        positive("lookahead", self.lookahead)?;
        positive("wall_margin", self.wall_margin)?;
        // The TDMA round must fit in one broadcast period.
        let cfg = self.radio_config(0);
        let dt_ns = (dt * 1e9).round().max(1.0) as u64;
        let slot = air_ns(&cfg, phase_frame_len()).div_ceil(dt_ns) * dt_ns;
        let period = 1e9 / self.rate;
        if (n as u64 * slot) as f64 > period {
            return Err(SimError::param(
                "rate",
                format!(
                    "{n} fish x {:.1} ms of air time per PHASE frame at {} baud do not fit in {:.1} ms",
                    slot as f64 * 1e-6,
                    self.baud,
                    period * 1e-6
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

/// Radio statistics of a formation run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RadioSummary {
    /// PHASE frames broadcast.
    pub frames_sent: u64,
    /// (frame, receiver) deliveries lost on the air.
    pub deliveries_lost: u64,
    /// Frames decoded by the receivers (CRC good).
    pub frames_received: u64,
    /// Frames the receivers' decoders dropped (CRC, COBS, length...).
    pub frames_corrupt: u64,
    /// Bits flipped on the air.
    pub bits_flipped: u64,
    /// Bytes written.
    pub bytes_sent: u64,
    /// Fraction of the air time used by the PHASE frames.
    pub utilization: f64,
}

/// The formation fields of the summary (`--json`; flattened into it).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FormationSummary {
    /// Number of fish.
    pub fish: usize,
    /// Diamond column lengths.
    pub diamond: Vec<usize>,
    /// Neighbour pairs (undirected edges of the graph of section 4.2.1).
    pub pairs: usize,
    /// max over neighbour pairs of |(phi_i1 - phi_j1) mod 2 pi - pi| at the
    /// end, rad.
    pub max_antiphase_error: f64,
    /// Mean over the last quarter of the run of the max-over-pairs error, rad.
    pub steady_antiphase_error: f64,
    /// First logged time after which the error stays below `tolerance`
    /// until the end, s (null: not synchronized).
    pub sync_time: Option<f64>,
    /// The tolerance of `sync_time`, rad.
    pub tolerance: f64,
    /// `sync_time` predicted by shoal-formation's coupled-CPG model (eq.
    /// 4.9, `simulate_coupled_cpgs`: exact phases, no radio, no physics)
    /// from the fish's first-joint phases at `coupling_start`, s.
    pub model_sync_time: Option<f64>,
    /// That model's max antiphase error at the end, rad.
    pub model_max_antiphase_error: f64,
    /// Whether the run ended early because a fish reached the far wall.
    pub ended_at_wall: bool,
    /// Radio statistics.
    pub radio: RadioSummary,
}

/// Per-frame formation data (aligned with `RunOutput::frames`).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct FormationRecord {
    /// Neighbour pairs (i < j).
    pub pairs: Vec<[usize; 2]>,
    /// Max-over-pairs antiphase error at every frame, rad.
    pub errors: Vec<f64>,
    /// (phi_i1 - phi_j1) mod 2 pi per frame and pair, row-major, rad.
    pub differences: Vec<f64>,
    /// Each fish's lane y, m.
    pub lanes: Vec<f64>,
}

/// The undirected neighbour pairs (i < j) of a formation.
pub fn neighbour_pairs(f: &Formation) -> Vec<[usize; 2]> {
    let mut v: Vec<[usize; 2]> = Vec::new();
    for (i, ns) in f.neighbour_lists().iter().enumerate() {
        for &j in ns {
            let p = [i.min(j), i.max(j)];
            if !v.contains(&p) {
                v.push(p);
            }
        }
    }
    v.sort_unstable();
    v
}

/// Max over `pairs` of the antiphase error of first-joint phases `phi1`.
pub fn max_pair_error(pairs: &[[usize; 2]], phi1: &[f64]) -> f64 {
    pairs
        .iter()
        .map(|p| antiphase_error(phi1[p[0]] - phi1[p[1]]))
        .fold(0.0, f64::max)
}

/// First time after which `errors` stays below `tol` (None if the last is not).
pub fn sync_time(times: &[f64], errors: &[f64], tol: f64, from: f64) -> Option<f64> {
    let last_bad = errors.iter().rposition(|&e| e >= tol);
    let k = match last_bad {
        None => 0,
        Some(k) if k + 1 < errors.len() => k + 1,
        Some(_) => return None,
    };
    times.get(k).map(|&t| t.max(from))
}

fn peer<E: std::fmt::Display>(what: &str) -> impl Fn(E) -> SimError + '_ {
    move |e| SimError::Peer(format!("{what}: {e}"))
}

#[derive(Clone, Copy)]
struct Rx {
    phase: f64,
    nu: f64,
    at_ns: u64,
}

/// The prediction of shoal-formation's coupled-CPG model from the
/// first-joint phases `phi1` at the coupling start: (sync time after the
/// coupling start, final error).
fn model_prediction(
    fs: &FormationScenario,
    table: &SpeedTable<f64>,
    f: &Formation,
    pairs: &[[usize; 2]],
    phi1: &[f64],
    t_end: f64,
) -> Result<(Option<f64>, f64), SimError> {
    let layer = TransitionLayer::new(table.clone());
    let cmd = layer.command(fs.freq, 0.0).map_err(peer("cpg"))?;
    let pat = cmd.pattern();
    let p = CoupledCpgParams {
        omega: cmd.omega(),
        amplitudes: *cmd.amplitudes(),
        biases: [pat[1], pat[2]],
        alpha: shoal_cpg::ALPHA_PER_HZ * fs.freq,
        mu: shoal_cpg::MU_PER_HZ * fs.freq,
        gamma: fs.gamma,
        t_on: 0.0,
        sign: 1.0,
    };
    let t_end = t_end.max(0.1);
    let run = simulate_coupled_cpgs(&f.graph(), &p, phi1, t_end, 1e-3, 0.04)
        .map_err(peer("formation"))?;
    let errors: Vec<f64> = (0..run.times.len())
        .map(|k| {
            let ph: Vec<f64> = (0..run.n).map(|i| run.phase(k, i, 0)).collect();
            max_pair_error(pairs, &ph)
        })
        .collect();
    Ok((
        sync_time(&run.times, &errors, fs.tolerance, 0.0),
        errors.last().copied().unwrap_or(f64::NAN),
    ))
}

/// Runs the formation scenario (`s.kind == Kind::Formation`).
pub fn run_formation(
    s: &Scenario,
    fs: &FormationScenario,
    monitor: &mut dyn Monitor,
) -> Result<RunOutput, SimError> {
    let tank = s
        .tank
        .clone()
        .unwrap_or_else(FormationScenario::default_tank);
    fs.validate(s.duration, s.dt, &tank)?;
    let form = fs.formation()?;
    let n = form.len();
    let neighbours = form.neighbour_lists();
    let pairs = neighbour_pairs(&form);
    let poses = fs.start_poses(&tank)?;
    let lanes: Vec<f64> = poses.iter().map(|p| p.y).collect();

    let mut world = World::new(s.dt)?;
    world.add_tank(&tank)?;
    let phi0: Vec<f64> = match &fs.initial_phases {
        Some(p) => p.clone(),
        None => {
            let mut rng = stream(s.seed, 0, 2);
            (0..n)
                .map(|_| rand::RngExt::random::<f64>(&mut rng) * std::f64::consts::TAU)
                .collect()
        }
    };
    let table = s.load_speed_table()?;
    for (i, p) in poses.iter().enumerate() {
        world.add_fish(
            s.fish.clone(),
            *p,
            Box::new(CpgGait::with_table(table.clone())?),
        )?;
        if let Some(f) = world.fish_mut(i) {
            f.gait_mut().shift_phase(phi0[i]);
        }
        world.set_command(i, fs.freq, 0.0)?;
    }
    let law =
        PhaseLaw::new(std::f64::consts::TAU * fs.freq, fs.gamma).map_err(peer("formation"))?;

    // The radio: one node per fish, TDMA slots of one frame's air time.
    let cfg = fs.radio_config(crate::camera::splitmix64(s.seed ^ 0xF0F0_5EED));
    let mut radio = SimRadio::new(n, cfg.clone()).map_err(peer("link"))?;
    let mut decoders = vec![Decoder::new(); n];
    let dt_ns = (s.dt * 1e9).round() as u64;
    let frame_len = phase_frame_len();
    let slot_ns = air_ns(&cfg, frame_len).div_ceil(dt_ns) * dt_ns;
    let period_ns = (1e9 / fs.rate).round() as u64;
    let mut next_tx: Vec<u64> = (0..n as u64).map(|i| i * slot_ns).collect();
    let mut seq = vec![0u8; n];
    let mut last: Vec<Vec<Option<Rx>>> = vec![vec![None; n]; n];
    let comp_s = match fs.estimator {
        Estimator::Sample => (cfg.latency_ns + air_ns(&cfg, frame_len)) as f64 * 1e-9,
        _ => 0.0,
    };
    let nu_wire = FreqCoarse::from_si_named(fs.freq, "freq").map_err(peer("link"))?;

    let mut camera = Camera::new(s.camera.clone(), stream(s.seed, 0, 3))?;
    let total = (s.duration / s.dt).round() as u64;
    let log_every = ((s.log_period / s.dt).round() as u64).max(1);
    let mut out = RunOutput::empty(Some(tank.clone()));
    let mut rec = FormationRecord {
        pairs: pairs.clone(),
        lanes: lanes.clone(),
        ..FormationRecord::default()
    };
    let phases1 =
        |w: &World| -> Vec<f64> { w.fish().iter().map(|f| f.gait().phases()[0]).collect() };
    let push_frame = |w: &World, out: &mut RunOutput, rec: &mut FormationRecord| {
        out.frames.push(frame(w));
        let ph = phases1(w);
        rec.errors.push(max_pair_error(&pairs, &ph));
        for p in &pairs {
            rec.differences.push(wrap_2pi(ph[p[0]] - ph[p[1]]));
        }
    };
    push_frame(&world, &mut out, &mut rec);
    out.events.push(Event {
        t: 0.0,
        kind: "command".into(),
        fish: None,
        text: format!(
            "diamond {:?}: {n} fish, {} neighbour pairs, nu = {} Hz",
            fs.diamond,
            pairs.len(),
            fs.freq
        ),
    });
    let settle = 0.25 * s.duration;
    let mut com_start: Option<(f64, Vec<f64>)> = None;
    let mut cam_speed = (0.0, 0u64);
    let mut phi_at_start: Option<Vec<f64>> = None;
    let mut coupled = false;
    let mut ended_at_wall = false;
    let mut est: Vec<f64> = Vec::with_capacity(4);
    let beat_frames = ((1.0 / (fs.freq * s.camera.period)).round() as usize).max(1);
    let mut history: Vec<Vec<Observation>> = vec![Vec::with_capacity(beat_frames + 1); n];
    for k in 0..total {
        let t_ns = k * dt_ns;
        let t = world.time();
        // Receive: every fish decodes what reached it by now.
        radio.advance(t_ns);
        for (i, dec) in decoders.iter_mut().enumerate() {
            let bytes = radio.recv(i);
            let li = &mut last[i];
            dec.feed_packets(&bytes, |p| {
                if let Message::Phase(ph) = p.message {
                    let j = p.header.src as usize;
                    if j < n {
                        li[j] = Some(Rx {
                            phase: ph.phase.si(),
                            nu: ph.nu.si(),
                            at_ns: t_ns,
                        });
                    }
                }
            });
        }
        // Broadcast: each fish in its slot sends its quantized phase.
        for i in 0..n {
            if t_ns >= next_tx[i] {
                let phi = world.fish()[i].gait().phases()[0];
                let q = quantize_bits(phi, fs.bits);
                let msg = Phase {
                    phase: Phase16::from_si(q).map_err(peer("link"))?,
                    nu: nu_wire,
                };
                let pkt = Packet::new(seq[i], i as u8, BROADCAST, Message::Phase(msg));
                seq[i] = seq[i].wrapping_add(1);
                let mut buf = [0u8; MAX_WIRE];
                let len = pkt.encode(&mut buf).map_err(peer("link"))?;
                radio.send(i, &buf[..len], t_ns).map_err(peer("link"))?;
                next_tx[i] += period_ns;
            }
        }
        // Couple: the law on the fish's own phase and its estimates.
        if fs.coupling && t + 1e-9 >= fs.coupling_start {
            if !coupled {
                coupled = true;
                phi_at_start = Some(phases1(&world));
                out.events.push(Event {
                    t,
                    kind: "coupling".into(),
                    fish: None,
                    text: format!("coupling on: gamma = {} /s", fs.gamma),
                });
            }
            for i in 0..n {
                est.clear();
                for &j in &neighbours[i] {
                    if let Some(r) = last[i][j] {
                        let age = match fs.estimator {
                            Estimator::Hold => 0.0,
                            _ => (t_ns - r.at_ns) as f64 * 1e-9 + comp_s,
                        };
                        est.push(r.phase + std::f64::consts::TAU * r.nu * age);
                    }
                }
                let own = world.fish()[i].gait().phases()[0];
                let delta = law.coupling(own, &est).map_err(peer("formation"))?;
                if let Some(f) = world.fish_mut(i) {
                    f.gait_mut().set_phase_input(delta);
                }
            }
        }
        world.step()?;
        if com_start.is_none() && world.time() >= settle {
            let xs = (0..n)
                .map(|i| world.fish_com(i).map(|c| c[0]).unwrap_or(0.0))
                .collect();
            com_start = Some((world.time(), xs));
        }
        // The host: camera poses only.
        if camera.due(&world) {
            let obs = camera.capture(&world);
            for o in &obs {
                // Average the poses over one beat: the head yaws at the beat
                // frequency, and steering on the raw heading would modulate
                // the offsets X at that frequency (docs/sim2d.md).
                let h = &mut history[o.fish];
                h.push(*o);
                if h.len() > beat_frames {
                    h.remove(0);
                }
                let m = h.len() as f64;
                let (sx, sy, ss, sc) = h.iter().fold((0.0, 0.0, 0.0, 0.0), |a, q| {
                    (
                        a.0 + q.x,
                        a.1 + q.y,
                        a.2 + q.heading.sin(),
                        a.3 + q.heading.cos(),
                    )
                });
                let avg = Observation {
                    x: sx / m,
                    y: sy / m,
                    heading: ss.atan2(sc),
                    ..*o
                };
                let x = steer_to(
                    &avg,
                    [avg.x + fs.lookahead, lanes[o.fish]],
                    fs.steer_gain,
                    fs.max_offset,
                );
                world.set_command(o.fish, fs.freq, x)?;
                if o.t >= settle {
                    cam_speed.0 += o.speed;
                    cam_speed.1 += 1;
                }
                if o.x + NOSE_M > tank.length - fs.wall_margin {
                    ended_at_wall = true;
                }
            }
            out.camera.extend(obs);
        }
        if (k + 1) % log_every == 0 || ended_at_wall || k + 1 == total {
            push_frame(&world, &mut out, &mut rec);
            monitor.tick(world.time(), (k + 1) as f64 / total as f64);
        }
        if ended_at_wall {
            out.events.push(Event {
                t: world.time(),
                kind: "far_wall".into(),
                fish: None,
                text: "a fish reached the far wall: run ended".into(),
            });
            break;
        }
    }
    let t_end = world.time();
    let speed = match &com_start {
        Some((t0, xs)) if t_end > *t0 => {
            let mut v = 0.0;
            for (i, x0) in xs.iter().enumerate() {
                v += (world.fish_com(i).map(|c| c[0]).unwrap_or(*x0) - x0) / (t_end - t0);
            }
            v / n as f64
        }
        _ => 0.0,
    };
    let times: Vec<f64> = out.frames.iter().map(|f| f.t).collect();
    let from = 0.75 * t_end;
    let tail: Vec<f64> = times
        .iter()
        .zip(&rec.errors)
        .filter(|(t, _)| **t >= from)
        .map(|(_, e)| *e)
        .collect();
    let steady = tail.iter().sum::<f64>() / tail.len().max(1) as f64;
    let start = if fs.coupling { fs.coupling_start } else { 0.0 };
    let (model_sync, model_err) = match &phi_at_start {
        Some(ph) => {
            let (ts, e) =
                model_prediction(fs, &table, &form, &pairs, ph, t_end - fs.coupling_start)?;
            (ts.map(|x| x + fs.coupling_start), e)
        }
        None => (None, max_pair_error(&pairs, &phases1(&world))),
    };
    let st = radio.stats();
    let mut corrupt = 0u64;
    let mut received = 0u64;
    for d in &decoders {
        let x = d.stats();
        received += x.frames as u64;
        corrupt += (x.cobs
            + x.too_long
            + x.too_short
            + x.bad_version
            + x.unknown_message
            + x.bad_length
            + x.crc
            + x.bad_payload) as u64;
    }
    let fsum = FormationSummary {
        fish: n,
        diamond: fs.diamond.clone(),
        pairs: pairs.len(),
        max_antiphase_error: rec.errors.last().copied().unwrap_or(f64::NAN),
        steady_antiphase_error: steady,
        sync_time: sync_time(&times, &rec.errors, fs.tolerance, start),
        tolerance: fs.tolerance,
        model_sync_time: model_sync,
        model_max_antiphase_error: model_err,
        ended_at_wall,
        radio: RadioSummary {
            frames_sent: st.writes,
            deliveries_lost: st.lost,
            frames_received: received,
            frames_corrupt: corrupt,
            bits_flipped: st.bits_flipped,
            bytes_sent: st.bytes_sent,
            utilization: if t_end > 0.0 {
                (st.bytes_sent * cfg.byte_ns()) as f64 * 1e-9 / t_end
            } else {
                0.0
            },
        },
    };
    if let Some(ts) = fsum.sync_time {
        out.events.push(Event {
            t: ts,
            kind: "synchronized".into(),
            fish: None,
            text: format!("antiphase within {} rad from {ts:.2} s on", fs.tolerance),
        });
        out.events.sort_by(|a, b| a.t.total_cmp(&b.t));
    }
    out.summary = Summary {
        kind: "formation".into(),
        seed: s.seed,
        sim_time_s: t_end,
        steps: world.steps(),
        speed_cm_s: Some(speed * 100.0),
        camera_speed_cm_s: Some(if cam_speed.1 > 0 {
            cam_speed.0 / cam_speed.1 as f64 * 100.0
        } else {
            0.0
        }),
        formation: Some(fsum),
        ..Summary::default()
    };
    out.formation = Some(rec);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_of_the_2_3_2_diamond() {
        let f = Formation::diamond(&[2, 3, 2]).unwrap();
        let p = neighbour_pairs(&f);
        // Same column: (0,1), (2,3), (3,4), (5,6); front-left: 3-0, 4-1, 5-2, 6-3.
        assert_eq!(
            p,
            vec![
                [0, 1],
                [0, 3],
                [1, 4],
                [2, 3],
                [2, 5],
                [3, 4],
                [3, 6],
                [5, 6]
            ]
        );
    }

    #[test]
    fn sync_time_is_the_last_crossing() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        assert_eq!(
            sync_time(&t, &[1.0, 0.05, 0.2, 0.05, 0.01], 0.1, 0.0),
            Some(3.0)
        );
        assert_eq!(sync_time(&t, &[1.0, 0.05, 0.2, 0.05, 0.3], 0.1, 0.0), None);
        assert_eq!(sync_time(&t, &[0.0; 5], 0.1, 2.0), Some(2.0));
    }

    #[test]
    fn default_fits_the_default_tank_and_not_a_narrow_one() {
        let fs = FormationScenario::default();
        fs.validate(20.0, 1e-3, &FormationScenario::default_tank())
            .unwrap();
        // The thesis's 3 m x 2 m tank holds the diamond (with little water).
        fs.validate(5.0, 1e-3, &TankParams::default()).unwrap();
        let narrow = TankParams {
            width: 1.0,
            ..TankParams::default()
        };
        assert!(fs.validate(5.0, 1e-3, &narrow).is_err());
    }
}
