//! Experiments as data: one TOML file describes one experiment (the fish,
//! the arena, the loop and ONE controller with its parameters) and runs the
//! same in the simulator and in the pool.
//!
//! ```toml
//! [[fish]]                 # one table per fish
//! address = 1              # link address, 1..=254
//! s = 0.5                  # personality (obstacle controller only)
//! start = { x = 0.65, y = 0.5, heading = 0.0 }
//!
//! [arena]                  # the tank, m; x along its length, y across
//! length = 3.0
//! width = 2.0
//!
//! [loop]                   # optional
//! rate_hz = 25.0           # the camera's 25 Hz (section 2.2)
//! baud = 115200            # the command radio
//! utilization = 0.8        # fraction of the channel the budget plans with
//!
//! [controller.goto]        # exactly one of goto, sequence, circle,
//! ...                      # formation, obstacle
//!
//! [poses]                  # optional; exactly one of:
//! udp = "0.0.0.0:9870"     #   the UDP pose feed to bind, or
//! # mcap = "run.mcap"      #   a log to replay (relative to this file)
//!
//! [radio]                  # optional; exactly one of:
//! shared = "/dev/ttyUSB0"  #   one radio for every fish, or
//! # per_fish = [{ address = 1, device = "/dev/ttyUSB0" }, ...]
//! ```
//!
//! `[poses]` and `[radio]` say where the camera and the radio of this
//! experiment are; `shoal control --poses/--radio` override them (e.g. the
//! simulator's pseudo-terminals instead of the pool's devices).
//!
//! The controller is an externally tagged enum ([`ControllerSpec`]): the
//! table under `[controller]` names the controller and holds only its
//! parameters, every table denies unknown keys, so an option that the
//! chosen controller does not read cannot be written (it is an error
//! naming the file, line and column). External tagging (rather than
//! `controller = "goto"` beside the parameters, serde's internal tagging)
//! keeps the toml crate's positions: serde buffers internally tagged
//! tables and the errors lose their lines.

use std::path::Path;

use serde::{Deserialize, Serialize};
use shoal_link::{Ack, Heartbeat, Message, Packet, SetGait};
use toml::Spanned;
use toml::de::{DeTable, DeValue};

use crate::circle::{Circle, CircleMode, CircleParams};
use crate::error::{ControlError, address, finite, in_range, positive_max};
use crate::formation::{FormationParams, FormationSwim};
use crate::goto::{GoTo, GoToParams};
use crate::obstacle::{ObstacleMember, ObstacleParams, ObstacleTask};
use crate::sequence::{Sequence, SequenceParams};
use crate::types::{Addressed, Controller, Event, Frame, Pose, Progress, Telemetry};

/// Largest arena side, m.
pub const MAX_ARENA_M: f64 = 1000.0;

/// The arena (`[arena]`): a rectangle [0, length] x [0, width] in the
/// camera's frame (m); the thesis's tank is 3 m x 2 m (section 6.1.1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    /// Length along x, m, (0, 1000].
    pub length: f64,
    /// Width along y, m, (0, 1000].
    pub width: f64,
}

impl Arena {
    /// The thesis's tank, 3 m x 2 m (section 6.1.1).
    pub const THESIS_TANK: Arena = Arena {
        length: 3.0,
        width: 2.0,
    };

    /// Checks the values (`prefix`: the table's name in errors).
    pub fn validate(&self, prefix: &str) -> Result<(), ControlError> {
        positive_max(&format!("{prefix}.length"), self.length, MAX_ARENA_M)?;
        positive_max(&format!("{prefix}.width"), self.width, MAX_ARENA_M)?;
        Ok(())
    }

    /// (x, y) must lie in the arena: an error naming `{prefix}.x` or
    /// `{prefix}.y`.
    pub fn check_point(&self, prefix: &str, x: f64, y: f64) -> Result<(), ControlError> {
        in_range(&format!("{prefix}.x"), x, 0.0, self.length)
            .and_then(|_| in_range(&format!("{prefix}.y"), y, 0.0, self.width))
            .map(|_| ())
            .map_err(|e| match e {
                ControlError::Invalid { field, reason } => ControlError::Invalid {
                    field,
                    reason: format!("{reason}: the point ({x}, {y}) is outside the arena"),
                },
                other => other,
            })
    }

    /// Whether (x, y) lies in the arena.
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= 0.0 && x <= self.length && y >= 0.0 && y <= self.width
    }
}

/// A start pose (`start = { x, y, heading }`): m, m, rad.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartPose {
    /// x, m.
    pub x: f64,
    /// y, m.
    pub y: f64,
    /// Heading, rad (default 0: along +x).
    #[serde(default)]
    pub heading: f64,
}

impl From<StartPose> for Pose {
    fn from(s: StartPose) -> Self {
        Pose {
            x: s.x,
            y: s.y,
            heading: s.heading,
        }
    }
}

/// One fish (`[[fish]]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FishSpec {
    /// Link address, 1..=254.
    pub address: u8,
    /// Personality s in (0, 1] (section 6.2.1); read by the obstacle
    /// controller only (an error with any other).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub s: Option<f64>,
    /// Start pose (where the simulator places the fish; the obstacle
    /// controller's `return_to_start` drives it back there).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<StartPose>,
}

fn default_rate() -> f64 {
    25.0
}
fn default_baud() -> u32 {
    115_200
}
fn default_utilization() -> f64 {
    0.8
}

/// The loop (`[loop]`): its rate and the command radio's budget.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopSpec {
    /// Cycle rate, Hz, (0, 1000] (default 25: the camera's 40 ms frames,
    /// section 2.2).
    #[serde(default = "default_rate")]
    pub rate_hz: f64,
    /// Baud rate (8N1) of the command radio, 1200..=10000000 (default
    /// 115200).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Fraction of the channel the budget may plan with, (0, 1] (default
    /// 0.8, as `radio::RadioConfig`; the rest absorbs collisions and
    /// timing slack).
    #[serde(default = "default_utilization")]
    pub utilization: f64,
}

impl Default for LoopSpec {
    fn default() -> Self {
        Self {
            rate_hz: default_rate(),
            baud: default_baud(),
            utilization: default_utilization(),
        }
    }
}

impl LoopSpec {
    /// Checks the values, and that the radio carries at least one command
    /// per second to each of `fish` fish.
    pub fn validate(&self, fish: usize) -> Result<(), ControlError> {
        positive_max("loop.rate_hz", self.rate_hz, 1000.0)?;
        if !(1200..=10_000_000).contains(&self.baud) {
            return Err(ControlError::invalid(
                "loop.baud",
                format!("must be in 1200..=10000000, got {}", self.baud),
            ));
        }
        positive_max("loop.utilization", self.utilization, 1.0)?;
        let b = self.command_budget_hz(fish);
        if b < 1.0 {
            return Err(ControlError::invalid(
                "loop.baud",
                format!(
                    "{} baud at {} utilization carries {b:.2} commands per second per fish to {fish} fish (at least 1 needed)",
                    self.baud, self.utilization
                ),
            ));
        }
        Ok(())
    }

    /// The radio budget (`shoal link budget`'s arithmetic for commands):
    /// the SET_GAIT + ACK exchanges per second each of `fish` fish can get
    /// in `utilization` of the channel after every node's 1 Hz heartbeat
    /// (8N1: 10 bits a byte).
    pub fn command_budget_hz(&self, fish: usize) -> f64 {
        let wire = |m: Message| Packet::new(0, 0, 0, m).wire_len() as f64;
        let exchange =
            wire(Message::SetGait(SetGait::default())) + wire(Message::Ack(Ack::default()));
        let heartbeats = (fish as f64 + 1.0) * wire(Message::Heartbeat(Heartbeat::default()));
        let bytes = f64::from(self.baud) / 10.0 * self.utilization - heartbeats;
        let n = fish.max(1) as f64;
        (bytes / (n * exchange)).max(0.0)
    }

    /// The largest rate at which one fish may be sent commands: the loop
    /// rate or the radio budget, whichever is lower, Hz.
    pub fn max_command_hz(&self, fish: usize) -> f64 {
        self.command_budget_hz(fish).min(self.rate_hz)
    }
}

/// The controller and its parameters (`[controller.NAME]`, exactly one).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerSpec {
    /// Go to a point and hold a heading (`[controller.goto]`).
    #[serde(rename = "goto")]
    GoTo(GoToParams),
    /// The timed sequence of Fig. 3.5 (`[controller.sequence]`).
    Sequence(SequenceParams),
    /// The circle of Fig. 3.7b (`[controller.circle]`).
    Circle(CircleParams),
    /// Formation swimming, section 4.3 (`[controller.formation]`).
    Formation(FormationParams),
    /// The obstacle-removal task, chapter 6 (`[controller.obstacle]`).
    Obstacle(ObstacleParams),
}

impl ControllerSpec {
    /// The controller's name (its table's name).
    pub fn name(&self) -> &'static str {
        match self {
            ControllerSpec::GoTo(_) => "goto",
            ControllerSpec::Sequence(_) => "sequence",
            ControllerSpec::Circle(_) => "circle",
            ControllerSpec::Formation(_) => "formation",
            ControllerSpec::Obstacle(_) => "obstacle",
        }
    }
}

/// Where the camera frames come from (`[poses]`, one key).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PosesSpec {
    /// `udp = "HOST:PORT"`: bind there and receive the JSON pose datagrams
    /// (`poses::parse_datagram`).
    Udp(String),
    /// `mcap = "FILE"`: replay the camera observations of a `shoal control`
    /// or `shoal sim` log at their recorded times; a relative path is
    /// relative to the scenario file.
    Mcap(String),
}

/// One fish's own radio device (`per_fish = [{ address, device }]`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FishPort {
    /// The fish's link address (one of the scenario's fish).
    pub address: u8,
    /// Its serial device.
    pub device: String,
}

/// Which serial devices reach the fish (`[radio]`, one key).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RadioSpec {
    /// `shared = "DEVICE"`: one radio, every fish addressed on it (the
    /// thesis's single radio, section 2.2).
    Shared(String),
    /// `per_fish = [{ address = 1, device = "..." }, ...]`: one device per
    /// fish, every scenario fish exactly once.
    PerFish(Vec<FishPort>),
}

impl PosesSpec {
    /// Checks the value (a `HOST:PORT` with a port number; a non-empty
    /// file name).
    pub fn validate(&self) -> Result<(), ControlError> {
        match self {
            PosesSpec::Udp(a) => {
                let port = a.rsplit_once(':').map(|(h, p)| (h, p.parse::<u16>()));
                match port {
                    Some((h, Ok(_))) if !h.is_empty() => Ok(()),
                    _ => Err(ControlError::invalid(
                        "poses.udp",
                        format!("must be HOST:PORT, e.g. \"0.0.0.0:9870\", got {a:?}"),
                    )),
                }
            }
            PosesSpec::Mcap(f) if f.trim().is_empty() => {
                Err(ControlError::invalid("poses.mcap", "must name a file"))
            }
            PosesSpec::Mcap(_) => Ok(()),
        }
    }
}

impl RadioSpec {
    /// Checks the value against the scenario's fish `addrs`.
    pub fn validate(&self, addrs: &[u8]) -> Result<(), ControlError> {
        match self {
            RadioSpec::Shared(d) if d.trim().is_empty() => {
                Err(ControlError::invalid("radio.shared", "must name a device"))
            }
            RadioSpec::Shared(_) => Ok(()),
            RadioSpec::PerFish(ports) => {
                for (i, p) in ports.iter().enumerate() {
                    let f = format!("radio.per_fish[{i}]");
                    if !addrs.contains(&p.address) {
                        return Err(ControlError::invalid(
                            format!("{f}.address"),
                            format!(
                                "fish {} is not one of the scenario's fish {addrs:?}",
                                p.address
                            ),
                        ));
                    }
                    if ports[..i].iter().any(|q| q.address == p.address) {
                        return Err(ControlError::invalid(
                            format!("{f}.address"),
                            format!("fish {} has two devices", p.address),
                        ));
                    }
                    if p.device.trim().is_empty() {
                        return Err(ControlError::invalid(
                            format!("{f}.device"),
                            "must name a device",
                        ));
                    }
                }
                if let Some(a) = addrs
                    .iter()
                    .find(|a| !ports.iter().any(|p| p.address == **a))
                {
                    return Err(ControlError::invalid(
                        "radio.per_fish",
                        format!("fish {a} has no device"),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// One experiment (module documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The fish (`[[fish]]`), at least one, addresses distinct.
    pub fish: Vec<FishSpec>,
    /// The arena.
    pub arena: Arena,
    /// The loop (`[loop]`, optional).
    #[serde(rename = "loop", default)]
    pub timing: LoopSpec,
    /// The controller.
    pub controller: ControllerSpec,
    /// Where the camera frames come from (`[poses]`, optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub poses: Option<PosesSpec>,
    /// Which devices reach the fish (`[radio]`, optional).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radio: Option<RadioSpec>,
}

/// A controller built from a scenario: one variant per controller, so that
/// a driver can reach a controller's own methods (e.g.
/// [`ObstacleTask::next_task`]) and still drive it as a [`Controller`].
#[derive(Debug, Clone)]
pub enum BuiltController {
    /// [`GoTo`].
    GoTo(GoTo),
    /// [`Sequence`].
    Sequence(Sequence),
    /// [`Circle`].
    Circle(Circle),
    /// [`FormationSwim`].
    Formation(FormationSwim),
    /// [`ObstacleTask`] (boxed: it is the largest).
    Obstacle(Box<ObstacleTask>),
}

impl BuiltController {
    fn inner(&self) -> &dyn Controller {
        match self {
            BuiltController::GoTo(c) => c,
            BuiltController::Sequence(c) => c,
            BuiltController::Circle(c) => c,
            BuiltController::Formation(c) => c,
            BuiltController::Obstacle(c) => &**c,
        }
    }

    fn inner_mut(&mut self) -> &mut dyn Controller {
        match self {
            BuiltController::GoTo(c) => c,
            BuiltController::Sequence(c) => c,
            BuiltController::Circle(c) => c,
            BuiltController::Formation(c) => c,
            BuiltController::Obstacle(c) => &mut **c,
        }
    }

    /// The obstacle task, if this is one.
    pub fn obstacle_mut(&mut self) -> Option<&mut ObstacleTask> {
        match self {
            BuiltController::Obstacle(c) => Some(&mut **c),
            _ => None,
        }
    }
}

impl Controller for BuiltController {
    fn name(&self) -> &'static str {
        self.inner().name()
    }
    fn step(&mut self, frame: &Frame, link: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        self.inner_mut().step(frame, link, out)
    }
    fn take_events(&mut self) -> Vec<Event> {
        self.inner_mut().take_events()
    }
    fn summary(&self) -> serde_json::Value {
        self.inner().summary()
    }
}

impl Scenario {
    /// The fish's addresses in file order.
    pub fn addresses(&self) -> Vec<u8> {
        self.fish.iter().map(|f| f.address).collect()
    }

    /// (address, start pose) in file order.
    pub fn start_poses(&self) -> Vec<(u8, Option<Pose>)> {
        self.fish
            .iter()
            .map(|f| (f.address, f.start.map(Pose::from)))
            .collect()
    }

    fn members(&self) -> Vec<ObstacleMember> {
        self.fish
            .iter()
            .map(|f| ObstacleMember {
                fish: f.address,
                personality: f.s,
                start: f.start.map(Pose::from),
            })
            .collect()
    }

    /// Checks every value: typed errors naming the field (dotted path as
    /// in the file, e.g. `controller.goto.law.nu`, `fish[2].s`).
    pub fn validate(&self) -> Result<(), ControlError> {
        self.arena.validate("arena")?;
        let n = self.fish.len();
        if n == 0 || n > 254 {
            return Err(ControlError::invalid(
                "fish",
                format!("needs 1..=254 [[fish]], got {n}"),
            ));
        }
        let is_obstacle = matches!(self.controller, ControllerSpec::Obstacle(_));
        for (i, f) in self.fish.iter().enumerate() {
            address(&format!("fish[{i}].address"), f.address)?;
            if self.fish[..i].iter().any(|o| o.address == f.address) {
                return Err(ControlError::invalid(
                    format!("fish[{i}].address"),
                    format!("fish {} appears twice", f.address),
                ));
            }
            if let Some(s) = f.s {
                if !is_obstacle {
                    return Err(ControlError::invalid(
                        format!("fish[{i}].s"),
                        format!(
                            "personalities are read only by the obstacle controller, not by {}",
                            self.controller.name()
                        ),
                    ));
                }
                in_range(&format!("fish[{i}].s"), s, f64::MIN_POSITIVE, 1.0)?;
            }
            if let Some(p) = f.start {
                finite(&format!("fish[{i}].start.x"), p.x)?;
                finite(&format!("fish[{i}].start.y"), p.y)?;
                finite(&format!("fish[{i}].start.heading"), p.heading)?;
                self.arena
                    .check_point(&format!("fish[{i}].start"), p.x, p.y)?;
            }
        }
        self.timing.validate(n)?;
        let addrs = self.addresses();
        match &self.controller {
            ControllerSpec::GoTo(p) => {
                p.validate("controller.goto")?;
                for (i, t) in p.target.iter().enumerate() {
                    if !addrs.contains(&t.fish) {
                        return Err(ControlError::invalid(
                            format!("controller.goto.target[{i}].fish"),
                            format!(
                                "fish {} is not one of the scenario's fish {addrs:?}",
                                t.fish
                            ),
                        ));
                    }
                    self.arena
                        .check_point(&format!("controller.goto.target[{i}]"), t.x, t.y)?;
                }
                if let Some(a) = addrs
                    .iter()
                    .find(|a| !p.target.iter().any(|t| t.fish == **a))
                {
                    return Err(ControlError::invalid(
                        "controller.goto.target",
                        format!("fish {a} has no target"),
                    ));
                }
            }
            ControllerSpec::Sequence(p) => p.validate("controller.sequence", &addrs)?,
            ControllerSpec::Circle(p) => {
                p.validate("controller.circle")?;
                if let CircleMode::ClosedLoop(c) = &p.mode {
                    let (cx, cy, r) = (c.centre[0], c.centre[1], c.radius);
                    if !(self.arena.contains(cx - r, cy - r) && self.arena.contains(cx + r, cy + r))
                    {
                        return Err(ControlError::invalid(
                            "controller.circle.mode.closed_loop.radius",
                            format!(
                                "the circle of radius {r} m around ({cx}, {cy}) leaves the {} m x {} m arena",
                                self.arena.length, self.arena.width
                            ),
                        ));
                    }
                }
            }
            ControllerSpec::Formation(p) => p.validate("controller.formation", &self.arena, n)?,
            ControllerSpec::Obstacle(p) => p.validate("controller.obstacle", &self.members())?,
        }
        if let Some(p) = &self.poses {
            p.validate()?;
        }
        if let Some(r) = &self.radio {
            r.validate(&addrs)?;
            self.relay_phase(matches!(r, RadioSpec::Shared(_)))?;
        }
        Ok(())
    }

    /// Whether the loop's radio relays PHASE frames (the formation's
    /// `phase_link = "relayed"`), for a radio that is one shared device
    /// (`radio_shared`) or one device per fish; an error when the choice
    /// cannot work on that radio ([`crate::PhaseLink::relay_on`]). False for every
    /// other controller.
    pub fn relay_phase(&self, radio_shared: bool) -> Result<bool, ControlError> {
        match &self.controller {
            ControllerSpec::Formation(p) => p
                .phase_link
                .relay_on(radio_shared, "controller.formation.phase_link"),
            _ => Ok(false),
        }
    }

    /// Builds the controller (validated first).
    pub fn build(&self) -> Result<BuiltController, ControlError> {
        self.validate()?;
        let addrs = self.addresses();
        Ok(match &self.controller {
            ControllerSpec::GoTo(p) => BuiltController::GoTo(GoTo::new(p)?),
            ControllerSpec::Sequence(p) => BuiltController::Sequence(Sequence::new(p, &addrs)?),
            ControllerSpec::Circle(p) => BuiltController::Circle(Circle::new(p, &addrs)?),
            ControllerSpec::Formation(p) => BuiltController::Formation(FormationSwim::new(
                p,
                &self.arena,
                &addrs,
                self.timing.rate_hz,
            )?),
            ControllerSpec::Obstacle(p) => {
                BuiltController::Obstacle(Box::new(ObstacleTask::new(p, &self.members())?))
            }
        })
    }

    /// The scenario's controller, ready to run (validated first). A
    /// scenario built in code can be invalid, hence the `Result`.
    pub fn controller(&self) -> Result<Box<dyn Controller>, ControlError> {
        Ok(Box::new(self.build()?))
    }

    /// Parses and validates TOML text; `file` names it in errors, which
    /// carry the line and column of the offending key or value
    /// (`file:line:column: message`).
    pub fn from_toml_str(text: &str, file: &str) -> Result<Self, ControlError> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            let (line, column) = e
                .span()
                .map(|sp| line_col(text, sp.start))
                .unwrap_or((0, 0));
            let msg = e.message().trim_end();
            let table = e
                .span()
                .map(|sp| table_at(text, sp.start))
                .unwrap_or_default();
            let reason = if msg.contains("wanted exactly 1 element") && table == "poses" {
                format!("[poses] holds exactly one of `udp` or `mcap`: {msg}")
            } else if msg.contains("wanted exactly 1 element") && table == "radio" {
                format!("[radio] holds exactly one of `shared` or `per_fish`: {msg}")
            } else if msg.contains("wanted exactly 1 element") {
                format!(
                    "[controller] holds exactly one controller table (goto, sequence, circle, formation or obstacle): {msg}"
                )
            } else {
                msg.to_string()
            };
            ControlError::Scenario {
                file: file.to_string(),
                line,
                column,
                reason,
            }
        })?;
        s.validate().map_err(|e| match e {
            ControlError::Invalid { field, reason } => {
                let (line, column) = locate(text, &field);
                ControlError::Scenario {
                    file: file.to_string(),
                    line,
                    column,
                    reason: format!("invalid `{field}`: {reason}"),
                }
            }
            other => other,
        })?;
        Ok(s)
    }

    /// Reads, parses and validates a scenario file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self, ControlError> {
        let path = path.as_ref();
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ControlError::Io {
            path: name.clone(),
            reason: e.to_string(),
        })?;
        Self::from_toml_str(&text, &name)
    }

    /// The scenario as TOML (parses back to the same scenario).
    pub fn to_toml(&self) -> Result<String, ControlError> {
        toml::to_string(self).map_err(|e| ControlError::invalid("scenario", e))
    }
}

/// The first key of the table header (`[name...]`) the byte offset is
/// under or on ("" before any header).
fn table_at(text: &str, offset: usize) -> String {
    let mut start = offset.min(text.len());
    while start > 0 && !text.is_char_boundary(start) {
        start -= 1;
    }
    let end = text[start..].find('\n').map_or(text.len(), |k| start + k);
    text[..end]
        .lines()
        .rev()
        .map(str::trim)
        .find(|l| l.starts_with('['))
        .map(|l| {
            l.trim_start_matches('[')
                .split(['.', ']'])
                .next()
                .unwrap_or("")
                .trim()
                .to_string()
        })
        .unwrap_or_default()
}

/// 1-based line and column of a byte offset.
fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let mut end = offset.min(text.len());
    while end > 0 && !text.is_char_boundary(end) {
        end -= 1;
    }
    let before = &text[..end];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|l| l.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

/// A dotted field path (`controller.goto.target[1].x`) as (key, indices).
fn segments(field: &str) -> Vec<(&str, Vec<usize>)> {
    field
        .split('.')
        .map(|seg| {
            let mut parts = seg.split('[');
            let key = parts.next().unwrap_or("");
            let idx = parts
                .filter_map(|p| p.trim_end_matches(']').parse().ok())
                .collect();
            (key, idx)
        })
        .collect()
}

/// Line and column of the deepest part of `field` present in `text` (the
/// key itself, or the table that lacks it); (0, 0) if none.
fn locate(text: &str, field: &str) -> (usize, usize) {
    let Ok(doc) = DeTable::parse(text) else {
        return (0, 0);
    };
    let mut best: Option<usize> = None;
    let mut table: &DeTable = doc.get_ref();
    'walk: for (key, idx) in segments(field) {
        let Some((k, v)) = table.iter().find(|(k, _)| k.get_ref().as_ref() == key) else {
            break;
        };
        best = Some(k.span().start);
        let mut value: &Spanned<DeValue> = v;
        for i in idx {
            match value.get_ref() {
                DeValue::Array(a) => match a.get(i) {
                    Some(e) => {
                        value = e;
                        best = Some(e.span().start);
                    }
                    None => break 'walk,
                },
                _ => break 'walk,
            }
        }
        match value.get_ref() {
            DeValue::Table(t) => table = t,
            _ => break,
        }
    }
    best.map_or((0, 0), |o| line_col(text, o))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOTO: &str = r#"
[[fish]]
address = 1

[[fish]]
address = 2
start = { x = 0.5, y = 0.5 }

[arena]
length = 3.0
width = 2.0

[controller.goto]
timeout = 60.0

[controller.goto.law]
nu = 1.5
tolerance = 0.1

[[controller.goto.target]]
fish = 1
x = 1.0
y = 1.0

[[controller.goto.target]]
fish = 2
x = 2.0
y = 1.0
heading = 3.14
"#;

    fn err(text: &str) -> String {
        Scenario::from_toml_str(text, "s.toml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn poses_and_radio_tables_parse_round_trip_and_are_checked() {
        let with = |extra: &str| format!("{GOTO}\n{extra}");
        let s = Scenario::from_toml_str(
            &with("[poses]\nudp = \"0.0.0.0:9870\"\n[radio]\nshared = \"/dev/ttyUSB0\"\n"),
            "s.toml",
        )
        .unwrap();
        assert_eq!(s.poses, Some(PosesSpec::Udp("0.0.0.0:9870".into())));
        assert_eq!(s.radio, Some(RadioSpec::Shared("/dev/ttyUSB0".into())));
        assert_eq!(
            Scenario::from_toml_str(&s.to_toml().unwrap(), "s.toml").unwrap(),
            s
        );
        let per = with(
            "[poses]\nmcap = \"run.mcap\"\n[radio]\nper_fish = [{ address = 2, device = \"/dev/b\" }, { address = 1, device = \"/dev/a\" }]\n",
        );
        let s = Scenario::from_toml_str(&per, "s.toml").unwrap();
        assert_eq!(s.poses, Some(PosesSpec::Mcap("run.mcap".into())));
        let Some(RadioSpec::PerFish(ports)) = &s.radio else {
            panic!("{:?}", s.radio)
        };
        assert_eq!(ports[1].device, "/dev/a");
        assert_eq!(
            Scenario::from_toml_str(&s.to_toml().unwrap(), "s.toml").unwrap(),
            s
        );
        // Without the tables there are none (the CLI must be told).
        let s = Scenario::from_toml_str(GOTO, "s.toml").unwrap();
        assert!(s.poses.is_none() && s.radio.is_none());
        // Errors name the table, the line and the problem.
        let lines = GOTO.lines().count();
        let e = err(&with("[poses]\nudp = \"h:1\"\nmcap = \"x\"\n"));
        assert!(
            e.contains("[poses] holds exactly one of `udp` or `mcap`"),
            "{e}"
        );
        let e = err(&with("[radio]\nshared = \"/dev/a\"\nper_fish = []\n"));
        assert!(e.contains("[radio] holds exactly one of"), "{e}");
        let e = err(&with("[poses]\nudp = \"localhost\"\n"));
        assert!(
            e.contains("invalid `poses.udp`") && e.contains("HOST:PORT"),
            "{e}"
        );
        let e = err(&with("[poses]\nudp = \"h:99999\"\n"));
        assert!(e.contains("invalid `poses.udp`"), "{e}");
        let e = err(&with("[poses]\ntcp = \"h:1\"\n"));
        assert!(e.contains("tcp"), "{e}");
        let e = err(&with("[radio]\nshared = \" \"\n"));
        assert!(e.contains("invalid `radio.shared`"), "{e}");
        let e = err(&with(
            "[radio]\nper_fish = [{ address = 1, device = \"/dev/a\" }, { address = 3, device = \"/dev/c\" }]\n",
        ));
        assert!(
            e.contains("radio.per_fish[1].address") && e.contains("not one of the scenario's fish"),
            "{e}"
        );
        let e = err(&with(
            "[radio]\nper_fish = [{ address = 1, device = \"/dev/a\" }]\n",
        ));
        assert!(e.contains("fish 2 has no device"), "{e}");
        let e = err(&with(
            "[radio]\nper_fish = [{ address = 1, device = \"/dev/a\" }, { address = 1, device = \"/dev/b\" }]\n",
        ));
        assert!(e.contains("fish 1 has two devices"), "{e}");
        let e = err(&with(
            "[radio]\nper_fish = [{ address = 1, device = \"/dev/a\", baud = 9600 }]\n",
        ));
        assert!(e.contains("baud"), "{e}");
        assert!(e.starts_with(&format!("s.toml:{}:", lines + 3)), "{e}");
    }

    #[test]
    fn a_goto_scenario_parses_and_builds() {
        let s = Scenario::from_toml_str(GOTO, "s.toml").unwrap();
        assert_eq!(s.addresses(), vec![1, 2]);
        assert_eq!(s.timing, LoopSpec::default());
        assert_eq!(s.controller.name(), "goto");
        let c = s.controller().unwrap();
        assert_eq!(c.name(), "goto");
        assert_eq!(s.start_poses()[1].1.unwrap().x, 0.5);
        // Round trip.
        let t = s.to_toml().unwrap();
        assert_eq!(Scenario::from_toml_str(&t, "t").unwrap(), s);
    }

    #[test]
    fn an_option_another_controller_reads_is_an_error_with_its_line() {
        // `lookahead` is a formation parameter; under goto it is unknown.
        let text = GOTO.replace("timeout = 60.0", "timeout = 60.0\nlookahead = 0.5");
        let e = err(&text);
        assert!(e.starts_with("s.toml:15:1:"), "{e}");
        assert!(e.contains("lookahead"), "{e}");
        // Inside a nested table, too.
        let text = GOTO.replace("tolerance = 0.1", "tolerance = 0.1\nwall_margin = 0.3");
        let e = err(&text);
        assert!(e.starts_with("s.toml:19:1:"), "{e}");
        assert!(e.contains("wall_margin"), "{e}");
        // And in an array of tables.
        let text = GOTO.replace("heading = 3.14", "heading = 3.14\nspeed = 1");
        let e = err(&text);
        assert!(e.starts_with("s.toml:30:1:"), "{e}");
        // At the top level.
        let e = err(&format!("seed = 3\n{GOTO}"));
        assert!(e.starts_with("s.toml:1:1:") && e.contains("seed"), "{e}");
    }

    #[test]
    fn one_controller_only_and_a_known_one() {
        let two = format!("{GOTO}\n[controller.circle]\nduration = 3.0\n");
        let e = err(&two);
        assert!(e.starts_with("s.toml:"), "{e}");
        assert!(e.contains("exactly one controller"), "{e}");
        let unknown = GOTO.replace("controller.goto", "controller.goto_to");
        let e = err(&unknown);
        assert!(e.starts_with("s.toml:13:") && e.contains("goto_to"), "{e}");
        let none = GOTO.split("[controller.goto]").next().unwrap().to_string();
        let e = err(&none);
        assert!(e.contains("controller"), "{e}");
    }

    #[test]
    fn bad_values_are_errors_at_their_line() {
        let e = err(&GOTO.replace("nu = 1.5", "nu = nan"));
        assert!(e.starts_with("s.toml:17:1:"), "{e}");
        assert!(e.contains("controller.goto.law.nu"), "{e}");
        let e = err(&GOTO.replace("tolerance = 0.1", "tolerance = inf"));
        assert!(e.starts_with("s.toml:18:1:"), "{e}");
        let e = err(&GOTO.replace("x = 2.0", "x = 7.0"));
        assert!(
            e.starts_with("s.toml:27:1:") && e.contains("outside the arena"),
            "{e}"
        );
        let e = err(&GOTO.replace("length = 3.0", "length = -3.0"));
        assert!(e.starts_with("s.toml:10:1:"), "{e}");
        // The second [[fish]]'s address, not the first's.
        let e = err(&GOTO.replace("address = 2", "address = 1"));
        assert!(
            e.starts_with("s.toml:6:1:") && e.contains("appears twice"),
            "{e}"
        );
        let e = err(&GOTO.replace("address = 2", "address = 300"));
        assert!(e.starts_with("s.toml:6:"), "{e}");
        // A personality is an obstacle parameter.
        let e = err(&GOTO.replace("address = 2", "address = 2\ns = 0.5"));
        assert!(
            e.starts_with("s.toml:7:1:") && e.contains("obstacle"),
            "{e}"
        );
        // A fish without a target.
        let e = err(&GOTO.replace("fish = 2\n", "fish = 1\n"));
        assert!(e.contains("two targets") || e.contains("no target"), "{e}");
    }

    #[test]
    fn loop_budget() {
        let l = LoopSpec::default();
        l.validate(5).unwrap();
        // 115200 baud, 0.8 of the channel, 5 fish: (9216 - 6 * 15) / (5 * 29).
        let b = l.command_budget_hz(5);
        assert!((b - (9216.0 - 90.0) / 145.0).abs() < 1e-9, "{b}");
        assert_eq!(l.max_command_hz(5), 25.0);
        let slow = LoopSpec { baud: 1200, ..l };
        assert_eq!(slow.validate(14).unwrap_err().field(), Some("loop.baud"));
        let bad = LoopSpec {
            rate_hz: f64::NAN,
            ..l
        };
        assert_eq!(bad.validate(1).unwrap_err().field(), Some("loop.rate_hz"));
    }

    #[test]
    fn locate_walks_tables_and_arrays() {
        let t = "[[fish]]\naddress = 1\n[[fish]]\naddress = 2\ns = 0.5\n[controller.obstacle]\ntasks = 3\n";
        assert_eq!(locate(t, "fish[1].s"), (5, 1));
        assert_eq!(locate(t, "fish[0].address"), (2, 1));
        assert_eq!(locate(t, "controller.obstacle.tasks"), (7, 1));
        // Absent key: the table that lacks it.
        assert_eq!(locate(t, "controller.obstacle.lambda").0, 6);
        assert_eq!(locate(t, "nothing"), (0, 0));
        assert_eq!(locate("not toml = = 1", "a"), (0, 0));
    }

    #[test]
    fn io_errors_name_the_path() {
        let e = Scenario::load("/nonexistent/x.toml").unwrap_err();
        assert!(matches!(e, ControlError::Io { .. }));
        assert!(e.to_string().starts_with("/nonexistent/x.toml: "), "{e}");
    }
}
