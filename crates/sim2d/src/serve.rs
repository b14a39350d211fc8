//! Software in the loop: the simulated tank as a stand-in for the pool
//! (`shoal sim --serve SCENARIO.toml`, issue 12).
//!
//! A [`Server`] takes a `shoal_control::Scenario` (the file `shoal control`
//! reads) and runs, paced to the wall clock:
//!
//! * **the world**: a [`World`] whose tank is the scenario's `[arena]`
//!   (inner corner at the origin, 5 cm walls); when the controller is
//!   `obstacle`, the thesis's divider at x = L/2 with its gap plugged by the
//!   obstacle ([`ObstacleParams::number`] 1, 2 or 3, with the controller's
//!   `obstacle_length`, `obstacle_thickness` and `success_displacement`).
//!   Every `[[fish]]` starts at its `start` pose, or, without one, on the
//!   default grid ([`default_start`]);
//! * **every fish's on-board program**: a shoal-fish controller built as
//!   the simulator's fleet builds it ([`crate::board::fish_config`],
//!   `Controller::new(config, table)`, the shipped simulator-tuned speed
//!   table) but with the fish's link address from the scenario (host 0) and
//!   a random session epoch (so that a host still running across a restart
//!   of the tank sees a new session), ticked at every physics step with
//!   the bytes its radio delivered by then; its angles are the servo
//!   targets of the step;
//! * **the radio**: pseudo-terminals ([`serialport::TTYPort::pair`]), one
//!   shared by every fish (every fish hears every byte the host writes;
//!   the fish's replies go onto the one line in fish order) or one per fish
//!   ([`RadioLayout`]). Each direction of each line is a [`Line`] at the
//!   scenario's `[loop] baud` (8N1): bytes are delivered no faster than
//!   baud/10 per second, queueing behind each other as on a UART. The fish
//!   hear only the host, not each other. The pty masters are never waited
//!   on (zero time-outs); a byte the host's side cannot take yet is kept
//!   (at most [`UNWRITTEN_CAP`] bytes, the oldest dropped beyond and
//!   counted);
//! * **the overhead camera**: [`Camera`] (3 mm / 0.02 rad noise, seeded by
//!   `seed`) at `[loop] rate_hz`, each frame sent as one UDP datagram of the
//!   pose feed (format version 1, `shoal_control::poses::encode_datagram`,
//!   positions rounded to 1 µm and angles to 1 µrad) with the obstacle's
//!   true pose when there is one;
//! * **the operator** of the obstacle task ([`Operator`]): in the pool a
//!   human puts the obstacle back between tasks; here the obstacle is put
//!   back in its gap ([`World::reset_obstacle`]) at a camera frame at which
//!   it is displaced (more than 1 cm or 0.03 rad from its gap pose) while
//!   every point of every fish is at least 0.3 m behind the obstacle's
//!   upstream face in the gap (back in the starting area). With
//!   `return_to_start = true` the obstacle controller drives the fish back
//!   itself and starts the next task when the camera sees the obstacle
//!   back.
//!
//! Time: the physics step `dt` (default 2 ms, the obstacle scenarios'
//! step) is the fish's clock and the datagrams' `t_us`; step k is run when
//! the wall clock since the start reaches k dt. A server that falls behind
//! runs steps back to back; more than [`MAX_LAG_S`] behind it gives up the
//! excess (counted as `slipped_s`) instead of racing. No step ever waits
//! for I/O.

use std::collections::VecDeque;
use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;
use serialport::{SerialPort, TTYPort};
use shoal_control::poses::encode_datagram;
use shoal_control::{ControllerSpec, Scenario};
use shoal_link::{Decoder, MAX_WIRE, Mode, Packet};

use crate::board::{Controller, SimTable, command_in_force, default_speed_table, fish_config};
use crate::camera::{Camera, CameraParams, stream};
use crate::error::SimError;
use crate::output::{Event, FishFrame, Frame, RunOutput, Summary};
use crate::params::FishParams;
use crate::world::{ObstacleParams, Pose2, TankParams, World};

/// Default physics step, s (the obstacle scenarios' 2 ms, docs/sim2d.md).
pub const DEFAULT_DT: f64 = crate::scenario::OBSTACLE_DT;
/// Longest the server runs behind the wall clock before it gives up the
/// excess, s.
pub const MAX_LAG_S: f64 = 0.25;
/// Bytes kept for the host's side of a pty that cannot take them yet; older
/// ones are dropped beyond this (a radio that nobody listens to).
pub const UNWRITTEN_CAP: usize = 4096;
/// Most bytes a [`Line`] holds in flight (beyond, new bytes are dropped and
/// counted): one second of the line at its baud rate, at least 4096.
pub fn line_capacity(baud: u32) -> usize {
    (baud as usize / 10).max(4096)
}

/// Clearance of the operator rule: every point of every fish at least this
/// far behind the obstacle's upstream face, m.
pub const OPERATOR_CLEARANCE: f64 = 0.3;
/// The operator puts the obstacle back when its centre is further than this
/// from its gap pose, m.
pub const OPERATOR_TOLERANCE_M: f64 = 0.01;
/// The operator also puts the obstacle back when it is turned by more
/// than this from its gap pose, rad.
pub const OPERATOR_TOLERANCE_RAD: f64 = 0.03;

/// How the fish share the radio.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum RadioLayout {
    /// One pseudo-terminal for every fish (addressed frames: the thesis's
    /// single radio; `shoal control --radio PATH`).
    Shared,
    /// One pseudo-terminal per fish (`shoal control --radio
    /// ADDR=PATH,...`).
    PerFish,
}

/// Settings of a [`Server`] beyond the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct ServeConfig {
    /// Where the camera's datagrams go.
    pub poses_to: SocketAddr,
    /// How the fish share the radio.
    pub radio: RadioLayout,
    /// Obstacle 1, 2 or 3 (1.6, 2.0, 2.5 kg; obstacle scenarios only).
    pub obstacle: u8,
    /// Seed of the camera's noise.
    pub seed: u64,
    /// Physics step, s: a whole number of microseconds in [1e-5, 0.01].
    pub dt: f64,
    /// End after this many seconds (wall clock), if set.
    pub duration: Option<f64>,
    /// A symlink to the shared pty at this path (shared radio only).
    pub link: Option<PathBuf>,
    /// Symlinks `DIR/fish-ADDR` to each fish's pty (per-fish radio only).
    pub link_dir: Option<PathBuf>,
    /// Keep a record of the true poses, the camera and the host's commands
    /// for an MCAP log or a PNG ([`Server::output`]); memory grows with the
    /// run (a frame per camera frame).
    pub record: bool,
    /// The fish's on-board formation coupling (formation scenarios only;
    /// `None` elsewhere).
    pub coupling: Option<Coupling>,
}

/// The on-board coupling of a served formation (eq. 4.9): what the robots'
/// own configuration holds in the pool, here set by the simulator as the
/// in-process formation run does ([`crate::formation_run`]). Every fish
/// broadcasts PHASE in its TDMA slot and couples to its neighbours in the
/// scenario's diamond (`Formation::diamond`, label order = the scenario's
/// fish order) from the start, with first-joint phases drawn uniformly
/// from the seed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coupling {
    /// Coupling gain gamma, 1/s, (0, 20] (1.5 as Fig. 4.6).
    pub gamma: f64,
    /// PHASE broadcasts per fish per second, Hz (5, as the in-process
    /// formation).
    pub rate: f64,
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            gamma: 1.5,
            rate: 5.0,
        }
    }
}

impl ServeConfig {
    /// The defaults (shared radio, obstacle 1, seed 1, [`DEFAULT_DT`], no
    /// duration, no links, no record), sending the camera to `poses_to`.
    pub fn new(poses_to: SocketAddr) -> Self {
        Self {
            poses_to,
            radio: RadioLayout::Shared,
            obstacle: 1,
            seed: 1,
            dt: DEFAULT_DT,
            duration: None,
            link: None,
            link_dir: None,
            record: false,
            coupling: None,
        }
    }
}

/// A served formation's on-board settings, derived from the scenario.
#[derive(Debug, Clone)]
struct ServedFormation {
    tdma: crate::formation_config::Tdma,
    estimator: shoal_fish::Estimator,
    gamma: f64,
    /// First-joint phase of each fish at the start, rad.
    phases: Vec<f64>,
    /// Each fish's neighbours' link addresses.
    neighbours: Vec<Vec<u8>>,
    /// Neighbour pairs (fish indices), for the summary's antiphase error.
    pairs: Vec<[usize; 2]>,
}

/// The diamond of the formation controller `p`, its TDMA slots on a
/// `baud` line, its neighbours and the seed's initial phases.
fn served_formation(
    p: &shoal_control::FormationParams,
    c: Coupling,
    baud: u32,
    addrs: &[u8],
    dt: f64,
    seed: u64,
) -> Result<ServedFormation, SimError> {
    if !(c.gamma.is_finite() && c.gamma > 0.0 && c.gamma <= 20.0) {
        return Err(SimError::param(
            "gamma",
            format!("must be in (0, 20] 1/s, got {}", c.gamma),
        ));
    }
    if !(c.rate.is_finite() && c.rate > 0.0 && c.rate <= 100.0) {
        return Err(SimError::param(
            "phase-rate",
            format!("must be in (0, 100] Hz, got {}", c.rate),
        ));
    }
    let fs = crate::formation_config::FormationScenario {
        diamond: p.diamond.clone(),
        freq: p.freq,
        gamma: c.gamma,
        rate: c.rate,
        baud,
        delay: 0.0,
        ..Default::default()
    };
    let form = fs.formation()?;
    if form.len() != addrs.len() {
        return Err(SimError::param(
            "diamond",
            format!("{} positions for {} fish", form.len(), addrs.len()),
        ));
    }
    let dt_us = crate::board::whole_us("dt", dt)?;
    let tdma = fs.tdma(addrs.len(), dt, dt_us)?;
    let mut rng = crate::camera::stream(seed, 0, 2);
    let phases = (0..addrs.len())
        .map(|_| rand::RngExt::random::<f64>(&mut rng) * std::f64::consts::TAU)
        .collect();
    let neighbours = form
        .neighbour_lists()
        .iter()
        .map(|l| l.iter().filter_map(|&j| addrs.get(j).copied()).collect())
        .collect();
    Ok(ServedFormation {
        tdma,
        estimator: fs.fish_estimator(),
        gamma: c.gamma,
        phases,
        neighbours,
        pairs: crate::formation_run::neighbour_pairs(&form),
    })
}

/// Parses `udp://HOST:PORT` (or `HOST:PORT`) into an address, resolving a
/// host name; errors name `--poses-to`.
pub fn parse_udp_target(spec: &str) -> Result<SocketAddr, SimError> {
    let plain = match spec.split_once("://") {
        Some(("udp", rest)) => rest,
        Some((scheme, _)) => {
            return Err(SimError::param(
                "poses-to",
                format!("{spec:?}: the pose feed is UDP (udp://HOST:PORT), not {scheme}"),
            ));
        }
        None => spec,
    };
    let mut addrs = plain.to_socket_addrs().map_err(|e| {
        SimError::param(
            "poses-to",
            format!("{spec:?}: not HOST:PORT or udp://HOST:PORT ({e})"),
        )
    })?;
    let a = addrs
        .next()
        .ok_or_else(|| SimError::param("poses-to", format!("{spec:?}: no address")))?;
    if a.port() == 0 {
        return Err(SimError::param("poses-to", format!("{spec:?}: port 0")));
    }
    Ok(a)
}

/// One direction of a serial line at `baud` (8N1: 10 bit times a byte).
///
/// A byte put on the line at t starts when the line is free (after the
/// bytes before it) and arrives at the far end one byte time later, so a
/// burst of n bytes from t is delivered at t + k 10/baud (k = 1..=n) and no
/// more than baud/10 bytes arrive in any second. Times are nanoseconds on
/// the caller's clock; arrival times are exact (kept in ns x baud).
#[derive(Debug, Clone)]
pub struct Line {
    baud: u32,
    /// When the line is free again, in ns x baud.
    free_at: u128,
    queue: VecDeque<(u64, u8)>,
    capacity: usize,
    accepted: u64,
    delivered: u64,
    overflow: u64,
}

/// Bit times of one 8N1 byte (start, 8 data, stop), in ns x baud.
const BYTE_NS_BAUD: u128 = 10 * 1_000_000_000;

impl Line {
    /// An idle line at `baud` (300..=10 000 000).
    pub fn new(baud: u32) -> Result<Self, SimError> {
        if !(300..=10_000_000).contains(&baud) {
            return Err(SimError::param(
                "baud",
                format!("must be in 300..=10000000, got {baud}"),
            ));
        }
        Ok(Self {
            baud,
            free_at: 0,
            queue: VecDeque::new(),
            capacity: line_capacity(baud),
            accepted: 0,
            delivered: 0,
            overflow: 0,
        })
    }

    /// The baud rate.
    pub fn baud(&self) -> u32 {
        self.baud
    }

    /// Puts `bytes` on the line at `now_ns`; returns how many were taken
    /// (the rest, beyond [`line_capacity`] bytes in flight, are dropped and
    /// counted in [`Line::overflow`]).
    pub fn push(&mut self, now_ns: u64, bytes: &[u8]) -> usize {
        let room = self.capacity.saturating_sub(self.queue.len());
        let n = bytes.len().min(room);
        let baud = u128::from(self.baud);
        for &b in &bytes[..n] {
            let start = self.free_at.max(u128::from(now_ns) * baud);
            self.free_at = start + BYTE_NS_BAUD;
            // Arrival: the first whole ns at or after the byte's end.
            let at = self.free_at.div_ceil(baud);
            self.queue
                .push_back((u64::try_from(at).unwrap_or(u64::MAX), b));
        }
        self.accepted += n as u64;
        self.overflow += (bytes.len() - n) as u64;
        n
    }

    /// Appends to `out` every byte that has arrived by `now_ns`, in order.
    pub fn pop_ready(&mut self, now_ns: u64, out: &mut Vec<u8>) {
        while let Some(&(at, b)) = self.queue.front() {
            if at > now_ns {
                break;
            }
            out.push(b);
            self.queue.pop_front();
            self.delivered += 1;
        }
    }

    /// Bytes on the line, not arrived yet.
    pub fn in_flight(&self) -> usize {
        self.queue.len()
    }

    /// When the last byte on the line arrives (ns), if any is in flight.
    pub fn drained_at(&self) -> Option<u64> {
        self.queue.back().map(|&(at, _)| at)
    }

    /// Bytes taken onto the line.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// Bytes delivered at the far end.
    pub fn delivered(&self) -> u64 {
        self.delivered
    }

    /// Bytes dropped because the line held [`line_capacity`] in flight.
    pub fn overflow(&self) -> u64 {
        self.overflow
    }
}

/// The operator rule of the obstacle task (module documentation): put the
/// obstacle back in its gap when it is displaced and every fish is back in
/// the starting area.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Operator {
    /// The obstacle's pose in its gap.
    pub gap: Pose2,
    /// x of the obstacle's upstream face in the gap, m.
    pub face_x: f64,
    /// How far behind the face every point of every fish must be, m.
    pub clearance: f64,
    /// Displacement of the centre that counts as displaced, m.
    pub tolerance_m: f64,
    /// Rotation that counts as displaced, rad.
    pub tolerance_rad: f64,
}

use shoal_control::steer::wrap_pi as wrap;

impl Operator {
    /// The rule for an obstacle `thickness` m thick whose gap pose is
    /// `gap`, with the constants [`OPERATOR_CLEARANCE`],
    /// [`OPERATOR_TOLERANCE_M`] and [`OPERATOR_TOLERANCE_RAD`].
    pub fn new(gap: Pose2, thickness: f64) -> Self {
        Self {
            gap,
            face_x: gap.x - thickness / 2.0,
            clearance: OPERATOR_CLEARANCE,
            tolerance_m: OPERATOR_TOLERANCE_M,
            tolerance_rad: OPERATOR_TOLERANCE_RAD,
        }
    }

    /// Whether the obstacle at `now` is out of its gap pose.
    pub fn displaced(&self, now: Pose2) -> bool {
        (now.x - self.gap.x).hypot(now.y - self.gap.y) > self.tolerance_m
            || wrap(now.heading - self.gap.heading).abs() > self.tolerance_rad
    }

    /// Whether every fish is back: `front_x` is the largest x of each
    /// fish's outline (its nose when it heads along +x). Not finite counts
    /// as not back.
    pub fn fish_clear(&self, front_x: impl IntoIterator<Item = f64>) -> bool {
        let limit = self.face_x - self.clearance;
        front_x.into_iter().all(|x| x <= limit)
    }

    /// Whether the operator puts the obstacle back now.
    pub fn should_reset(&self, now: Pose2, front_x: impl IntoIterator<Item = f64>) -> bool {
        self.displaced(now) && self.fish_clear(front_x)
    }
}

/// Where a fish without a `start` pose is placed, fish `index` (file
/// order) of `n`: columns 0.5 m apart from x0 = `first_x` toward -x, up to
/// max(1, floor(0.7 W / 0.25)) fish a column, evenly spread over the middle
/// 70 % of the width W, heading +x. `first_x` is L/4 in an open tank and
/// 0.85 m before the divider in the obstacle tank (the simulator's obstacle
/// start line).
pub fn default_start(index: usize, n: usize, width: f64, first_x: f64) -> Pose2 {
    let per_col = ((0.7 * width / 0.25).floor() as usize).max(1);
    let col = index / per_col;
    let in_col = n.saturating_sub(col * per_col).min(per_col).max(1);
    let row = index % per_col;
    Pose2 {
        x: first_x - 0.5 * col as f64,
        y: width * (0.15 + 0.7 * (row as f64 + 0.5) / in_col as f64),
        heading: 0.0,
    }
}

/// The outline of a fish of `body` placed with joint 1 at `p`: nose and
/// tail tip (fin trailing edge) along the heading.
fn placed_ends(p: Pose2, fish: &FishParams) -> [[f64; 2]; 2] {
    let b = &fish.body;
    let (c, s) = (p.heading.cos(), p.heading.sin());
    let tail = b.link_lengths.iter().sum::<f64>() + b.fin_chord;
    [
        [p.x + b.head_length * c, p.y + b.head_length * s],
        [p.x - tail * c, p.y - tail * s],
    ]
}

/// One radio port as the tank sees it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RadioInfo {
    /// The pty the host opens (`/dev/pts/N`).
    pub path: String,
    /// The symlink made to it, if any.
    pub link: Option<PathBuf>,
    /// The fish it serves (link addresses).
    pub fish: Vec<u8>,
}

/// What a radio port carried (summary).
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct PortSummary {
    /// The pty.
    pub path: String,
    /// The fish it serves.
    pub fish: Vec<u8>,
    /// Bytes the host wrote (read from the pty).
    pub host_bytes: u64,
    /// Frames in them (decoded by a sniffer).
    pub host_frames: u64,
    /// Bytes delivered to the fish.
    pub delivered_to_fish: u64,
    /// Bytes the fish sent.
    pub fish_bytes: u64,
    /// Bytes the host's side of the pty took.
    pub written_to_host: u64,
    /// Bytes dropped: lines full ([`line_capacity`]) or the host's side
    /// not reading ([`UNWRITTEN_CAP`]).
    pub dropped: u64,
    /// Longest a byte of the host's waited for the line (queue plus its
    /// own air time), ms.
    pub max_host_delay_ms: f64,
}

/// One fish at the end (summary).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FishSummary {
    /// Link address.
    pub address: u8,
    /// Mode at the end: idle, swim or safe.
    pub mode: String,
    /// The (nu, X) in force at the end ((0, 0) when stopped).
    pub command: (f64, f64),
    /// Frames the fish accepted from the host.
    pub host_frames: u32,
    /// Commands it applied (answered with an ACK).
    pub commands: u32,
    /// Times it lost its host (safe state).
    pub link_losses: u32,
    /// True pose of its head at the end.
    pub pose: Pose2,
}

/// Why the server stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ServeEnd {
    /// The stop flag (SIGINT, SIGTERM).
    Stopped,
    /// The duration passed.
    Duration,
}

/// What a run of the server did (`shoal sim --serve --json`, last line).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServeSummary {
    /// The scenario's controller.
    pub controller: String,
    /// Why it ended.
    pub end: ServeEnd,
    /// Wall-clock time served, s.
    pub wall_s: f64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Physics steps.
    pub steps: u64,
    /// Physics step, s.
    pub dt: f64,
    /// Longest the simulation was behind the wall clock at a step, ms.
    pub max_lag_ms: f64,
    /// Time given up after falling more than [`MAX_LAG_S`] behind, s.
    pub slipped_s: f64,
    /// Camera frames sent.
    pub frames_sent: u64,
    /// Datagrams that could not be sent (no route, buffer full).
    pub send_errors: u64,
    /// Largest datagram, bytes.
    pub max_datagram_bytes: usize,
    /// Times the operator put the obstacle back.
    pub operator_resets: u64,
    /// The obstacle's true pose at the end, if there is one.
    pub obstacle: Option<Pose2>,
    /// The radio ports.
    pub radios: Vec<PortSummary>,
    /// The fish.
    pub fish: Vec<FishSummary>,
    /// A served formation's synchronisation at the end (with the on-board
    /// coupling only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub formation: Option<ServedSync>,
}

/// How close a served formation is to the antiphase pattern.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ServedSync {
    /// Neighbour pairs of the diamond.
    pub pairs: usize,
    /// Largest |wrap(phi_i1 - phi_j1) - pi| over the pairs at the end, rad.
    pub max_antiphase_error: f64,
    /// PHASE frames the fish used (summed over the fish).
    pub phases_used: u64,
}

/// One pseudo-terminal and the two directions of its line.
struct Port {
    master: TTYPort,
    /// Held open so that the pty stays up between host processes (a host
    /// that closes its port clears the exclusive flag it set: serialport
    /// does TIOCNXCL on close).
    _slave: TTYPort,
    path: String,
    /// Indices of the fish it serves.
    fish: Vec<usize>,
    down: Line,
    up: Line,
    unwritten: VecDeque<u8>,
    sniff: Decoder,
    summary: PortSummary,
    rx: Vec<u8>,
    /// Host bytes after the last frame delimiter, held until the frame
    /// ends, so that the fish's own frames can be put between whole host
    /// frames on a shared line.
    held: Vec<u8>,
    /// What each fish of this port sent last step (fish index, bytes): on
    /// a shared radio every fish hears the others.
    air: Vec<(usize, Vec<u8>)>,
}

impl Port {
    fn open(fish: Vec<usize>, addresses: Vec<u8>, baud: u32) -> Result<Self, SimError> {
        let (mut master, slave) =
            TTYPort::pair().map_err(|e| SimError::io("pseudo-terminal", e))?;
        master
            .set_timeout(Duration::ZERO)
            .map_err(|e| SimError::io("pseudo-terminal", e))?;
        let path = slave
            .name()
            .ok_or_else(|| SimError::io("pseudo-terminal", "the slave has no name"))?;
        Ok(Self {
            master,
            _slave: slave,
            summary: PortSummary {
                path: path.clone(),
                fish: addresses,
                ..PortSummary::default()
            },
            path,
            fish,
            down: Line::new(baud)?,
            up: Line::new(baud)?,
            unwritten: VecDeque::new(),
            sniff: Decoder::new(),
            rx: Vec::new(),
            held: Vec::new(),
            air: Vec::new(),
        })
    }

    fn io(&self, e: std::io::Error) -> SimError {
        SimError::io(&self.path, e)
    }

    /// Takes what the host wrote onto the down line at `now_ns`.
    fn read_host(
        &mut self,
        now_ns: u64,
        mut record: Option<&mut Vec<(u64, Packet)>>,
    ) -> Result<(), SimError> {
        let mut buf = [0u8; 1024];
        loop {
            match self.master.read(&mut buf) {
                Ok(0) => break,
                Ok(n) => {
                    let bytes = &buf[..n];
                    self.down.push(now_ns, bytes);
                    if let Some(at) = self.down.drained_at() {
                        let ms = at.saturating_sub(now_ns) as f64 * 1e-6;
                        self.summary.max_host_delay_ms = self.summary.max_host_delay_ms.max(ms);
                    }
                    self.summary.host_bytes += n as u64;
                    let frames = &mut self.summary.host_frames;
                    let rec = record.as_deref_mut();
                    match rec {
                        Some(r) => self.sniff.feed_packets(bytes, |p| {
                            *frames += 1;
                            if p.message.is_command() {
                                r.push((now_ns, p));
                            }
                        }),
                        None => self.sniff.feed_packets(bytes, |_| *frames += 1),
                    }
                    if n < buf.len() {
                        break;
                    }
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    break;
                }
                Err(e) => return Err(self.io(e)),
            }
        }
        self.rx.clear();
        self.down.pop_ready(now_ns, &mut self.rx);
        self.summary.delivered_to_fish += self.rx.len() as u64;
        if self.fish.len() > 1 {
            // Whole host frames only (up to the last delimiter), the rest
            // held: the fish's frames are spliced in at a frame boundary.
            // More than a frame's worth without a delimiter is no frame:
            // it goes to the fish (whose decoders drop it) rather than
            // growing here.
            let mut all = std::mem::take(&mut self.held);
            all.extend_from_slice(&self.rx);
            let cut = all.iter().rposition(|&b| b == 0).map_or(0, |k| k + 1);
            self.held = all.split_off(cut);
            if self.held.len() > 2 * MAX_WIRE {
                all.append(&mut self.held);
            }
            self.rx = all;
        }
        Ok(())
    }

    /// Puts what the fish sent on the up line and hands what has arrived to
    /// the host's side, as far as it takes it.
    fn write_host(&mut self, now_ns: u64, ready: &mut Vec<u8>) -> Result<(), SimError> {
        ready.clear();
        self.up.pop_ready(now_ns, ready);
        self.unwritten.extend(ready.iter());
        while !self.unwritten.is_empty() {
            let (a, _) = self.unwritten.as_slices();
            match self.master.write(a) {
                Ok(0) => break,
                Ok(n) => {
                    self.unwritten.drain(..n);
                    self.summary.written_to_host += n as u64;
                }
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::TimedOut | ErrorKind::WouldBlock | ErrorKind::Interrupted
                    ) =>
                {
                    break;
                }
                Err(e) => return Err(self.io(e)),
            }
        }
        if self.unwritten.len() > UNWRITTEN_CAP {
            let n = self.unwritten.len() - UNWRITTEN_CAP;
            self.unwritten.drain(..n);
            self.summary.dropped += n as u64;
        }
        Ok(())
    }

    fn summary(&self) -> PortSummary {
        let mut s = self.summary.clone();
        s.fish_bytes = self.up.accepted() + self.up.overflow();
        s.dropped += self.up.overflow() + self.down.overflow();
        s
    }
}

/// A symlink made by the server, removed when it ends (if it still points
/// to the server's pty).
struct Symlink {
    path: PathBuf,
    target: String,
}

impl Symlink {
    fn make(path: &Path, target: &str) -> Result<Self, SimError> {
        match std::fs::symlink_metadata(path) {
            Ok(m) if m.file_type().is_symlink() => {
                std::fs::remove_file(path).map_err(|e| SimError::io(path.display(), e))?;
            }
            Ok(_) => {
                return Err(SimError::io(
                    path.display(),
                    "exists and is not a symlink (not replaced)",
                ));
            }
            Err(e) if e.kind() == ErrorKind::NotFound => {}
            Err(e) => return Err(SimError::io(path.display(), e)),
        }
        std::os::unix::fs::symlink(target, path).map_err(|e| SimError::io(path.display(), e))?;
        Ok(Self {
            path: path.to_path_buf(),
            target: target.to_string(),
        })
    }
}

impl Drop for Symlink {
    fn drop(&mut self) {
        if std::fs::read_link(&self.path).is_ok_and(|t| t == Path::new(&self.target)) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}

/// One fish's board.
struct Board {
    address: u8,
    ctl: Controller,
    mode: Mode,
}

fn mode_name(m: Mode) -> &'static str {
    match m {
        Mode::Idle => "idle",
        Mode::Swim => "swim",
        Mode::Safe => "safe",
        Mode::Host => "host",
    }
}

/// The tank serving a scenario (module documentation).
pub struct Server {
    cfg: ServeConfig,
    controller: String,
    world: World,
    fish_params: FishParams,
    boards: Vec<Board>,
    ports: Vec<Port>,
    radios: Vec<RadioInfo>,
    _links: Vec<Symlink>,
    camera: Camera,
    socket: UdpSocket,
    operator: Option<Operator>,
    dt_us: u64,
    tx: Vec<u8>,
    rxk: Vec<u8>,
    ready: Vec<u8>,
    /// The served formation's neighbour pairs (fish indices).
    pairs: Option<Vec<[usize; 2]>>,
    record: Option<RunOutput>,
    /// The record's log while the tank runs ([`Server::attach_log`]).
    log: Option<crate::log::SimLog<std::io::BufWriter<std::fs::File>>>,
    frames_sent: u64,
    send_errors: u64,
    max_datagram: usize,
    operator_resets: u64,
    max_lag_s: f64,
    slipped_s: f64,
    wall_s: f64,
}

impl Server {
    /// Builds the tank, the fish, the ptys, the camera's socket and the
    /// links for `scenario` (validated first). Every error (a bad
    /// scenario, a fish that does not fit the tank, a pty or socket that
    /// cannot be opened, a link path taken) comes before anything runs.
    pub fn new(scenario: &Scenario, cfg: ServeConfig) -> Result<Self, SimError> {
        let control = SimError::Control;
        scenario.validate().map_err(control)?;
        let dt_us = u64::from(crate::board::whole_us("dt", cfg.dt)?);
        let mut world = World::new(cfg.dt)?;
        let arena = scenario.arena;
        let tank = TankParams {
            length: arena.length,
            width: arena.width,
            ..TankParams::default()
        };
        world.add_tank(&tank)?;
        let obstacle_params = match &scenario.controller {
            ControllerSpec::Obstacle(p) => {
                if !(1..=3).contains(&cfg.obstacle) {
                    return Err(SimError::param(
                        "obstacle",
                        format!("must be 1, 2 or 3, got {}", cfg.obstacle),
                    ));
                }
                let ob = ObstacleParams {
                    length: p.obstacle_length,
                    thickness: p.obstacle_thickness,
                    success_displacement: p.success_displacement,
                    x: arena.length / 2.0,
                    ..ObstacleParams::number(cfg.obstacle)
                };
                world.add_obstacle(&ob)?;
                Some(ob)
            }
            _ => None,
        };
        let fish_params = FishParams::default();
        let n = scenario.fish.len();
        let first_x = match &obstacle_params {
            Some(ob) => (ob.x - 0.85).max(0.3),
            None => arena.length / 4.0,
        };
        for (i, f) in scenario.fish.iter().enumerate() {
            let pose = match f.start {
                Some(s) => Pose2 {
                    x: s.x,
                    y: s.y,
                    heading: s.heading,
                },
                None => default_start(i, n, arena.width, first_x),
            };
            let field = format!("fish[{i}].start");
            let ends = placed_ends(pose, &fish_params);
            for p in ends {
                if !(p[0] > 0.0 && p[0] < arena.length && p[1] > 0.0 && p[1] < arena.width) {
                    return Err(SimError::param(
                        &field,
                        format!(
                            "fish {} at ({:.3}, {:.3}, {:.3} rad) does not fit the {} m x {} m tank: \
                             its body runs from its nose {:.2} m ahead of the pose to its tail {:.2} m behind",
                            f.address,
                            pose.x,
                            pose.y,
                            pose.heading,
                            arena.length,
                            arena.width,
                            fish_params.body.head_length,
                            fish_params.body.link_lengths.iter().sum::<f64>()
                                + fish_params.body.fin_chord
                        ),
                    ));
                }
            }
            if let Some(ob) = &obstacle_params {
                let band = (
                    ob.x - ob.thickness / 2.0 - 0.01,
                    ob.x + ob.thickness / 2.0 + 0.01,
                );
                let (a, b) = (ends[0][0].min(ends[1][0]), ends[0][0].max(ends[1][0]));
                if a < band.1 && b > band.0 {
                    return Err(SimError::param(
                        &field,
                        format!(
                            "fish {} at x = {:.3} m overlaps the divider at x = {} m",
                            f.address, pose.x, ob.x
                        ),
                    ));
                }
            }
            world.add_fish(fish_params.clone(), pose)?;
        }
        let table: SimTable = default_speed_table()?;
        let addrs = scenario.addresses();
        let formation = match (&scenario.controller, cfg.coupling) {
            (ControllerSpec::Formation(p), Some(c)) => Some(served_formation(
                p,
                c,
                scenario.timing.baud,
                &addrs,
                cfg.dt,
                cfg.seed,
            )?),
            (_, Some(_)) => {
                return Err(SimError::param(
                    "gamma",
                    "the on-board coupling is for formation scenarios only",
                ));
            }
            (_, None) => None,
        };
        let mut boards = Vec::with_capacity(n);
        for (i, f) in scenario.fish.iter().enumerate() {
            let mut c = fish_config(usize::from(f.address) - 1, dt_us as u32)?;
            c.epoch = shoal_link::session::SessionConfig::random_epoch();
            if let Some(sf) = &formation {
                c.phase_period_us = sf.tdma.period_us;
                c.phase_offset_us = sf.tdma.start_us + i as u32 * sf.tdma.slot_us;
                c.phase_bits = 16;
            }
            let fish_err = |source: shoal_fish::FishError| SimError::FishAt {
                address: f.address,
                source,
            };
            let mut ctl = Controller::new(c, table.clone()).map_err(fish_err)?;
            if let Some(sf) = &formation {
                ctl.shift_phases(sf.phases[i]).map_err(fish_err)?;
                ctl.set_coupling(sf.gamma, &sf.neighbours[i], sf.estimator)
                    .map_err(fish_err)?;
            }
            boards.push(Board {
                address: f.address,
                mode: ctl.mode(),
                ctl,
            });
        }
        let baud = scenario.timing.baud;
        let mut ports = Vec::new();
        match cfg.radio {
            RadioLayout::Shared => ports.push(Port::open((0..n).collect(), addrs.clone(), baud)?),
            RadioLayout::PerFish => {
                for (i, &a) in addrs.iter().enumerate() {
                    ports.push(Port::open(vec![i], vec![a], baud)?);
                }
            }
        }
        let mut links = Vec::new();
        let mut radios: Vec<RadioInfo> = ports
            .iter()
            .map(|p| RadioInfo {
                path: p.path.clone(),
                link: None,
                fish: p.summary.fish.clone(),
            })
            .collect();
        match (&cfg.link, &cfg.link_dir, cfg.radio) {
            (Some(_), _, RadioLayout::PerFish) => {
                return Err(SimError::param(
                    "link",
                    "names the shared radio's pty: use --link-dir with one radio per fish",
                ));
            }
            (_, Some(_), RadioLayout::Shared) => {
                return Err(SimError::param(
                    "link-dir",
                    "makes one link per fish: use --link with the shared radio",
                ));
            }
            _ => {}
        }
        if let (Some(path), Some(r)) = (&cfg.link, radios.first_mut()) {
            links.push(Symlink::make(path, &r.path)?);
            r.link = Some(path.clone());
        }
        if let Some(dir) = &cfg.link_dir {
            std::fs::create_dir_all(dir).map_err(|e| SimError::io(dir.display(), e))?;
            for r in radios.iter_mut() {
                let path = dir.join(format!("fish-{}", r.fish.first().copied().unwrap_or(0)));
                links.push(Symlink::make(&path, &r.path)?);
                r.link = Some(path);
            }
        }
        let camera = Camera::new(
            CameraParams {
                period: 1.0 / scenario.timing.rate_hz,
                ..CameraParams::default()
            },
            stream(cfg.seed, u64::MAX, 0),
        )?;
        let bind = if cfg.poses_to.is_ipv4() {
            "0.0.0.0:0"
        } else {
            "[::]:0"
        };
        let socket = UdpSocket::bind(bind).map_err(|e| SimError::io("camera socket", e))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| SimError::io("camera socket", e))?;
        if let Some(d) = cfg.duration
            && !(d.is_finite() && d > 0.0 && d <= crate::scenario::MAX_DURATION)
        {
            return Err(SimError::param(
                "duration",
                format!(
                    "must be in (0, {}] s, got {d}",
                    crate::scenario::MAX_DURATION
                ),
            ));
        }
        let operator = world
            .obstacle_params()
            .map(|(p, gap)| Operator::new(gap, p.thickness));
        let record = cfg.record.then(|| RunOutput {
            obstacle: world.obstacle_params().map(|(p, s)| (p.clone(), s)),
            summary: Summary {
                kind: "serve".into(),
                seed: cfg.seed,
                ..Summary::default()
            },
            ..RunOutput::empty(Some(tank.clone()))
        });
        let mut server = Self {
            controller: scenario.controller.name().to_string(),
            cfg,
            world,
            fish_params,
            boards,
            ports,
            radios,
            _links: links,
            camera,
            socket,
            operator,
            dt_us,
            tx: vec![0; shoal_fish::OUTBOX * MAX_WIRE],
            rxk: Vec::new(),
            ready: Vec::new(),
            pairs: formation.map(|f| f.pairs),
            record,
            log: None,
            frames_sent: 0,
            send_errors: 0,
            max_datagram: 0,
            operator_resets: 0,
            max_lag_s: 0.0,
            slipped_s: 0.0,
            wall_s: 0.0,
        };
        server.record_frame();
        Ok(server)
    }

    /// The radio ports: which pty serves which fish.
    pub fn radios(&self) -> &[RadioInfo] {
        &self.radios
    }

    /// The `--radio` argument of `shoal control` for these ports: the
    /// shared pty's path, or `ADDR=PATH,...` (links preferred to pty paths).
    pub fn radio_arg(&self) -> String {
        let path = |r: &RadioInfo| {
            r.link
                .as_ref()
                .map(|l| l.display().to_string())
                .unwrap_or_else(|| r.path.clone())
        };
        match self.cfg.radio {
            RadioLayout::Shared => self.radios.first().map(path).unwrap_or_default(),
            RadioLayout::PerFish => self
                .radios
                .iter()
                .map(|r| format!("{}={}", r.fish.first().copied().unwrap_or(0), path(r)))
                .collect::<Vec<_>>()
                .join(","),
        }
    }

    /// The settings.
    pub fn config(&self) -> &ServeConfig {
        &self.cfg
    }

    /// The world.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The on-board program of the fish with link address `address`.
    pub fn fish(&self, address: u8) -> Option<&Controller> {
        self.boards
            .iter()
            .find(|b| b.address == address)
            .map(|b| &b.ctl)
    }

    /// Simulated time, µs (the fish's clock and the datagrams' `t_us`).
    pub fn now_us(&self) -> u64 {
        self.world.steps() * self.dt_us
    }

    fn event(&mut self, kind: &str, fish: Option<usize>, text: String) {
        let t = self.world.time();
        if let Some(r) = self.record.as_mut() {
            r.events.push(Event {
                t,
                kind: kind.into(),
                fish,
                text,
            });
        }
    }

    /// One physics step at the current simulated time t: the radio
    /// delivers what arrived by t, every fish ticks and its replies go on
    /// the line, the servo targets are applied and the world steps; then
    /// the camera takes its frame if one is due (and the operator acts).
    pub fn step(&mut self) -> Result<(), SimError> {
        let now_us = self.now_us();
        let now_ns = now_us * 1000;
        for p in 0..self.ports.len() {
            let record = self.record.as_mut().map(|r| &mut r.link_tx);
            let port = &mut self.ports[p];
            port.read_host(now_ns, record)?;
            let air = std::mem::take(&mut port.air);
            for &k in &port.fish {
                // The host's frames and, on a shared line, what the other
                // fish sent in the last step.
                self.rxk.clear();
                self.rxk.extend_from_slice(&port.rx);
                for (j, bytes) in &air {
                    if *j != k {
                        self.rxk.extend_from_slice(bytes);
                    }
                }
                let b = &mut self.boards[k];
                let out = b.ctl.tick(now_us, &self.rxk, &mut self.tx);
                self.world.set_targets(k, out.angles)?;
                if out.tx_len > 0 {
                    port.up.push(now_ns, &self.tx[..out.tx_len]);
                    if port.fish.len() > 1 {
                        port.air.push((k, self.tx[..out.tx_len].to_vec()));
                    }
                }
            }
            port.write_host(now_ns, &mut self.ready)?;
        }
        for k in 0..self.boards.len() {
            let mode = self.boards[k].ctl.mode();
            if mode != self.boards[k].mode {
                self.boards[k].mode = mode;
                let a = self.boards[k].address;
                self.event("mode", Some(k), format!("fish {a}: {}", mode_name(mode)));
            }
        }
        self.world.step()?;
        if self.camera.due(&self.world) {
            self.camera_frame()?;
        }
        Ok(())
    }

    fn camera_frame(&mut self) -> Result<(), SimError> {
        let obs = self.camera.capture(&self.world);
        let t_us = self.now_us();
        let round = |v: f64| (v * 1e6).round() / 1e6;
        let fish = obs
            .iter()
            .filter_map(|o| {
                Some(shoal_control::Observation {
                    fish: self.boards.get(o.fish)?.address,
                    pose: shoal_control::Pose {
                        x: round(o.x),
                        y: round(o.y),
                        heading: round(o.heading),
                    },
                    speed: round(o.speed),
                })
            })
            .collect();
        let obstacle = self.world.obstacle_pose().map(|p| shoal_control::Pose {
            x: round(p.x),
            y: round(p.y),
            heading: round(p.heading),
        });
        let frame = shoal_control::Frame {
            t_us,
            fish,
            obstacle,
        };
        let bytes = encode_datagram(&frame)?;
        self.max_datagram = self.max_datagram.max(bytes.len());
        match self.socket.send_to(&bytes, self.cfg.poses_to) {
            Ok(_) => self.frames_sent += 1,
            Err(_) => self.send_errors += 1,
        }
        if let Some(r) = self.record.as_mut() {
            r.camera.extend(obs.iter().copied());
        }
        self.operate()?;
        self.record_frame();
        if let (Some(log), Some(r)) = (self.log.as_mut(), self.record.as_ref()) {
            log.advance(r)?;
        }
        Ok(())
    }

    /// Writes the record while the tank runs into `log` (an MCAP file
    /// flushed every simulated second, a live view, or both), from the
    /// next camera frame on; needs [`ServeConfig::record`].
    pub fn attach_log(
        &mut self,
        log: crate::log::SimLog<std::io::BufWriter<std::fs::File>>,
    ) -> Result<(), SimError> {
        if self.record.is_none() {
            return Err(SimError::param("record", "a log needs ServeConfig::record"));
        }
        self.log = Some(log);
        Ok(())
    }

    /// Logs the rest of the record into the attached log and closes it
    /// (after [`Server::run`]); returns its writer, if there was a file.
    pub fn finish_log(&mut self) -> Result<Option<std::io::BufWriter<std::fs::File>>, SimError> {
        match (self.log.take(), self.output()) {
            (Some(log), Some(out)) => log.finish(&out),
            _ => Ok(None),
        }
    }

    /// The operator rule at a camera frame.
    fn operate(&mut self) -> Result<(), SimError> {
        let (Some(op), Some(now)) = (self.operator, self.world.obstacle_pose()) else {
            return Ok(());
        };
        let fronts: Vec<f64> = (0..self.boards.len())
            .map(|i| {
                self.world
                    .fish_outline(i)
                    .map(|o| o.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max))
                    .unwrap_or(f64::INFINITY)
            })
            .collect();
        if op.should_reset(now, fronts) {
            self.world.reset_obstacle();
            self.operator_resets += 1;
            let text = format!(
                "operator: obstacle put back in its gap from ({:.3}, {:.3}, {:.3} rad)",
                now.x, now.y, now.heading
            );
            self.event("operator_reset", None, text);
        }
        Ok(())
    }

    fn record_frame(&mut self) {
        let Some(r) = self.record.as_mut() else {
            return;
        };
        let w = &self.world;
        let fish = (0..w.fish().len())
            .filter_map(|i| {
                let f = &w.fish()[i];
                let ctl = &self.boards.get(i)?.ctl;
                Some(FishFrame {
                    pose: w.fish_pose(i)?.0,
                    com: w.fish_com(i)?,
                    outline: w.fish_outline(i)?,
                    joints: f.angles(),
                    targets: f.targets(),
                    phases: shoal_cpg::Cpg::phases(ctl.cpg()),
                    command: command_in_force(ctl),
                    heading: crate::output::heading_of(ctl),
                })
            })
            .collect();
        r.frames.push(Frame {
            t: w.time(),
            fish,
            obstacle: w.obstacle_pose(),
        });
    }

    /// Runs paced to the wall clock until `stop` is set or the configured
    /// duration has passed (module documentation).
    pub fn run(&mut self, stop: &AtomicBool) -> Result<ServeSummary, SimError> {
        let start = Instant::now();
        let dt_ns = self.dt_us * 1000;
        let mut origin_ns: u64 = 0; // wall ns at which simulated time 0 was due
        let duration = self.cfg.duration.map(Duration::from_secs_f64);
        let max_lag_ns = (MAX_LAG_S * 1e9) as u64;
        let end = loop {
            if stop.load(Ordering::Relaxed) {
                break ServeEnd::Stopped;
            }
            let wall = start.elapsed();
            if duration.is_some_and(|d| wall >= d) {
                break ServeEnd::Duration;
            }
            let wall_ns = u64::try_from(wall.as_nanos()).unwrap_or(u64::MAX);
            let sim_ns = self.now_us() * 1000;
            let due_ns = origin_ns + sim_ns;
            if wall_ns >= due_ns {
                let lag = wall_ns - due_ns;
                if lag > max_lag_ns {
                    let give_up = lag - max_lag_ns;
                    origin_ns += give_up;
                    self.slipped_s += give_up as f64 * 1e-9;
                }
                self.max_lag_s = self.max_lag_s.max(lag.min(max_lag_ns) as f64 * 1e-9);
                self.step()?;
            } else {
                let wait = Duration::from_nanos((due_ns - wall_ns).min(dt_ns));
                std::thread::sleep(wait);
            }
        };
        self.wall_s = start.elapsed().as_secs_f64();
        Ok(self.summary(end))
    }

    /// The summary now, with `end` as the reason.
    pub fn summary(&self, end: ServeEnd) -> ServeSummary {
        ServeSummary {
            controller: self.controller.clone(),
            end,
            wall_s: self.wall_s,
            sim_time_s: self.world.time(),
            steps: self.world.steps(),
            dt: self.cfg.dt,
            max_lag_ms: self.max_lag_s * 1e3,
            slipped_s: self.slipped_s,
            frames_sent: self.frames_sent,
            send_errors: self.send_errors,
            max_datagram_bytes: self.max_datagram,
            operator_resets: self.operator_resets,
            obstacle: self.world.obstacle_pose(),
            radios: self.ports.iter().map(Port::summary).collect(),
            fish: self
                .boards
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    let s = b.ctl.status();
                    FishSummary {
                        address: b.address,
                        mode: mode_name(s.mode).to_string(),
                        command: command_in_force(&b.ctl),
                        host_frames: s.link.host_frames,
                        commands: s.link.commands,
                        link_losses: s.link.link_losses,
                        pose: self.world.fish_pose(i).map(|p| p.0).unwrap_or_default(),
                    }
                })
                .collect(),
            formation: self.pairs.as_ref().map(|pairs| {
                let phi1: Vec<f64> = self
                    .boards
                    .iter()
                    .map(|b| shoal_cpg::Cpg::phases(b.ctl.cpg())[0])
                    .collect();
                ServedSync {
                    pairs: pairs.len(),
                    max_antiphase_error: crate::formation_run::max_pair_error(pairs, &phi1),
                    phases_used: self
                        .boards
                        .iter()
                        .map(|b| u64::from(b.ctl.status().link.phases))
                        .sum(),
                }
            }),
        }
    }

    /// The record of the run (true poses every camera frame, the camera's
    /// observations, the host's commands on `/link/tx`, mode changes and
    /// operator resets as events), for [`crate::log::write_mcap_file`] and
    /// [`crate::render::render_png`]; `None` unless
    /// [`ServeConfig::record`].
    pub fn output(&self) -> Option<RunOutput> {
        let mut out = self.record.clone()?;
        out.summary.sim_time_s = self.world.time();
        out.summary.steps = self.world.steps();
        Some(out)
    }

    /// The fish's physical parameters (every fish has the defaults).
    pub fn fish_params(&self) -> &FishParams {
        &self.fish_params
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use shoal_link::session::{Session, SessionConfig};
    use shoal_link::{Message, SetGait};

    #[test]
    fn a_line_delivers_no_faster_than_baud_over_ten() {
        let mut l = Line::new(115_200).unwrap();
        // 1152 bytes at t = 0 take exactly 100 ms at 11 520 bytes/s.
        let data: Vec<u8> = (0..1152).map(|i| i as u8).collect();
        assert_eq!(l.push(0, &data), 1152);
        let mut out = Vec::new();
        l.pop_ready(50_000_000, &mut out);
        assert_eq!(out.len(), 576);
        l.pop_ready(99_999_999, &mut out);
        assert_eq!(out.len(), 1151);
        l.pop_ready(100_000_000, &mut out);
        assert_eq!(out, data);
        assert_eq!(l.in_flight(), 0);
        // The first byte of a burst arrives one byte time (86.8 us) after
        // it was put on an idle line, not before.
        l.push(200_000_000, &[1, 2]);
        let mut o = Vec::new();
        l.pop_ready(200_086_805, &mut o);
        assert!(o.is_empty());
        l.pop_ready(200_086_806, &mut o);
        assert_eq!(o, vec![1]);
        // Bytes pushed while the line is busy queue behind it.
        l.push(200_100_000, &[3]);
        assert_eq!(l.drained_at(), Some(200_260_417));
        // 9600 baud: 960 bytes per second, in any window.
        let mut s = Line::new(9600).unwrap();
        for k in 0..100u64 {
            s.push(k * 10_000_000, &[0; 20]); // 2000 bytes/s offered
        }
        let mut got = Vec::new();
        s.pop_ready(1_000_000_000, &mut got);
        assert_eq!(got.len(), 960);
        assert_eq!((s.accepted(), s.delivered()), (2000, 960));
        assert!(Line::new(299).is_err() && Line::new(10_000_001).is_err());
    }

    #[test]
    fn a_full_line_drops_and_counts() {
        let mut l = Line::new(9600).unwrap();
        assert_eq!(line_capacity(9600), 4096);
        assert_eq!(l.push(0, &[0; 5000]), 4096);
        assert_eq!(l.overflow(), 904);
    }

    #[test]
    fn the_operator_waits_for_a_displaced_obstacle_and_every_fish_back() {
        let gap = Pose2 {
            x: 1.5,
            y: 1.0,
            heading: 0.0,
        };
        let op = Operator::new(gap, 0.08);
        assert!((op.face_x - 1.46).abs() < 1e-12);
        let pushed = Pose2 { x: 1.65, ..gap };
        // Fish noses 0.3 m or more behind the face (x <= 1.16): reset.
        assert!(op.should_reset(pushed, [0.81, 1.16, 0.5]));
        // One fish still near the face, or beyond it: no reset.
        assert!(!op.should_reset(pushed, [0.81, 1.17]));
        assert!(!op.should_reset(pushed, [0.81, 1.7]));
        assert!(!op.should_reset(pushed, [f64::NAN]));
        // Not displaced (camera-size errors): no reset, wherever the fish.
        assert!(!op.should_reset(
            Pose2 {
                x: 1.505,
                y: 1.005,
                heading: 0.02
            },
            [0.5]
        ));
        // Displaced sideways or turned counts.
        assert!(op.should_reset(Pose2 { y: 1.02, ..gap }, [0.5]));
        assert!(op.should_reset(
            Pose2 {
                heading: -0.05,
                ..gap
            },
            [0.5]
        ));
        assert!(!op.should_reset(
            Pose2 {
                heading: std::f64::consts::TAU,
                ..gap
            },
            [0.5]
        ));
        // No fish: nothing to wait for.
        assert!(op.should_reset(pushed, []));
    }

    #[test]
    fn the_default_layout_fills_columns_behind_the_first() {
        // 3 fish in a 2 m tank: one column, as the simulator's obstacle runs.
        let p: Vec<Pose2> = (0..3).map(|i| default_start(i, 3, 2.0, 0.65)).collect();
        assert!(p.iter().all(|q| q.x == 0.65 && q.heading == 0.0));
        assert!((p[0].y - 2.0 * (0.15 + 0.7 / 6.0)).abs() < 1e-12);
        assert!((p[1].y - 1.0).abs() < 1e-12);
        // 7 fish: 5 a column, then 2 more 0.5 m behind, spread over the width.
        let q: Vec<Pose2> = (0..7).map(|i| default_start(i, 7, 2.0, 1.0)).collect();
        assert!(q[..5].iter().all(|a| a.x == 1.0));
        assert!(q[5..].iter().all(|a| a.x == 0.5));
        assert!((q[5].y - 2.0 * (0.15 + 0.7 * 0.25)).abs() < 1e-12);
    }

    #[test]
    fn udp_targets_parse_and_bad_ones_are_named() {
        assert_eq!(
            parse_udp_target("udp://127.0.0.1:9870").unwrap(),
            "127.0.0.1:9870".parse().unwrap()
        );
        assert_eq!(parse_udp_target("127.0.0.1:5").unwrap().port(), 5);
        for bad in [
            "tcp://127.0.0.1:1",
            "udp://nohost",
            "udp://127.0.0.1:0",
            "x:y:z",
        ] {
            let e = parse_udp_target(bad).unwrap_err().to_string();
            assert!(e.contains("poses-to"), "{bad}: {e}");
        }
    }

    const GOTO: &str = r#"
[[fish]]
address = 3
start = { x = 0.5, y = 1.0 }
[[fish]]
address = 7
[arena]
length = 3.0
width = 2.0
[controller.goto]
[[controller.goto.target]]
fish = 3
x = 2.0
y = 1.0
[[controller.goto.target]]
fish = 7
x = 2.0
y = 0.5
"#;

    fn server(text: &str, radio: RadioLayout) -> Server {
        let sc = Scenario::from_toml_str(text, "t.toml").unwrap();
        let sink = UdpSocket::bind("127.0.0.1:0").unwrap();
        let mut cfg = ServeConfig::new(sink.local_addr().unwrap());
        cfg.radio = radio;
        Server::new(&sc, cfg).unwrap()
    }

    /// A host session on the pty's slave: a SET_GAIT reaches fish `addr`
    /// through the line and its ACK comes back.
    fn command_over_the_pty(s: &mut Server, port: usize, addr: u8) {
        let path = s.radios()[port].path.clone();
        let mut host =
            shoal_link::transport::SerialTransport::open(&path, 115_200, Duration::from_millis(1))
                .unwrap();
        use shoal_link::transport::Transport;
        let mut session = Session::new(SessionConfig::new(0, Mode::Host)).unwrap();
        session.send(addr, Message::SetGait(SetGait::new(1.5, 0.2).unwrap()), 0);
        while let Some(p) = session.pop_outgoing() {
            host.send_packet(&p).unwrap();
        }
        let mut dec = Decoder::new();
        let mut acked = false;
        let mut buf = [0u8; 512];
        for _ in 0..200 {
            s.step().unwrap();
            let n = host.read(&mut buf, Duration::ZERO).unwrap();
            dec.feed_packets(&buf[..n], |p| {
                if matches!(p.message, Message::Ack(_)) && p.header.src == addr {
                    acked = true;
                }
            });
        }
        assert!(acked, "no ACK from fish {addr}");
        let st = s.fish(addr).unwrap().status();
        assert_eq!(st.mode, Mode::Swim);
        assert!((st.cmd_nu - 1.5).abs() < 1e-9);
    }

    #[test]
    fn a_command_written_to_the_shared_pty_reaches_its_fish_only() {
        let mut s = server(GOTO, RadioLayout::Shared);
        assert_eq!(s.radios().len(), 1);
        assert_eq!(s.radios()[0].fish, vec![3, 7]);
        assert_eq!(s.radio_arg(), s.radios()[0].path);
        // Fish 7 has no start: the default layout's second place.
        let p = s.world().fish_pose(1).unwrap().0;
        assert!((p.x - 0.75).abs() < 1e-3, "{p:?}");
        command_over_the_pty(&mut s, 0, 7);
        assert_eq!(s.fish(3).unwrap().status().mode, Mode::Idle);
        let sum = s.summary(ServeEnd::Stopped);
        let port = &sum.radios[0];
        assert!(port.host_frames >= 1 && port.delivered_to_fish == port.host_bytes);
        assert!(port.written_to_host > 0 && port.dropped == 0);
        // 200 steps of 2 ms: camera frames at 2 ms (the first step), then
        // every 40 ms up to 400 ms.
        assert_eq!(sum.steps, 200);
        assert_eq!(sum.frames_sent, 11);
    }

    #[test]
    fn garbage_without_delimiters_is_not_held_and_a_command_still_gets_through() {
        let mut s = server(GOTO, RadioLayout::Shared);
        let path = s.radios()[0].path.clone();
        {
            let mut host = shoal_link::transport::SerialTransport::open(
                &path,
                115_200,
                Duration::from_millis(1),
            )
            .unwrap();
            use shoal_link::transport::Transport;
            // 3000 bytes without a frame delimiter, then whole frames.
            host.write_all(&[0x55; 3000]).unwrap();
            for _ in 0..200 {
                s.step().unwrap();
                assert!(s.ports[0].held.len() <= 2 * MAX_WIRE + 1024);
            }
        }
        command_over_the_pty(&mut s, 0, 3);
    }

    #[test]
    fn one_pty_per_fish() {
        let mut s = server(GOTO, RadioLayout::PerFish);
        assert_eq!(s.radios().len(), 2);
        assert_eq!(
            s.radio_arg(),
            format!("3={},7={}", s.radios()[0].path, s.radios()[1].path)
        );
        command_over_the_pty(&mut s, 0, 3);
        assert_eq!(s.fish(7).unwrap().status().mode, Mode::Idle);
    }

    #[test]
    fn the_obstacle_tank_has_its_obstacle_and_bad_starts_are_errors() {
        let text = r#"
[[fish]]
address = 1
[[fish]]
address = 2
[arena]
length = 3.0
width = 2.0
[controller.obstacle]
tasks = 1
"#;
        let s = server(text, RadioLayout::Shared);
        let (ob, gap) = s.world().obstacle_params().unwrap();
        assert_eq!((gap.x, ob.mass, ob.length), (1.5, 1.6, 0.98));
        assert!((s.world().fish_pose(0).unwrap().0.x - 0.65).abs() < 1e-3);
        let sc = Scenario::from_toml_str(text, "t.toml").unwrap();
        let sink = "127.0.0.1:9".parse().unwrap();
        let mut cfg = ServeConfig::new(sink);
        cfg.obstacle = 4;
        assert!(Server::new(&sc, cfg.clone()).is_err());
        // A fish whose tail is in the wall, one on the divider.
        for start in ["{ x = 0.1, y = 1.0 }", "{ x = 1.45, y = 0.2 }"] {
            let t = text.replacen(
                "address = 1\n",
                &format!("address = 1\nstart = {start}\n"),
                1,
            );
            let sc = Scenario::from_toml_str(&t, "t.toml").unwrap();
            let e = Server::new(&sc, ServeConfig::new(sink)).err().unwrap();
            assert!(e.to_string().contains("fish[0].start"), "{e}");
        }
    }
}
