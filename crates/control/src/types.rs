//! What a host controller sees and what it emits: camera observations in,
//! addressed commands out (section 2.2: the overhead camera gives every
//! fish's pose every 40 ms; the host sends commands over the radio).

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// A planar pose in the tank frame: x, y (m) and heading (rad,
/// counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Pose {
    /// x (m).
    pub x: f64,
    /// y (m).
    pub y: f64,
    /// Heading (rad).
    pub heading: f64,
}

/// One camera observation of one fish.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Observation {
    /// The fish's link address (1..=254).
    pub fish: u8,
    /// Head pose (m, rad).
    pub pose: Pose,
    /// Speed from differenced positions (m/s).
    pub speed: f64,
}

/// One camera frame: every fish seen, and the obstacle if there is one.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize, JsonSchema)]
pub struct Frame {
    /// Capture time (µs, the pose source's clock).
    pub t_us: u64,
    /// The fish seen in this frame.
    pub fish: Vec<Observation>,
    /// The obstacle's pose (chapter 6), if the scene has one.
    pub obstacle: Option<Pose>,
}

impl Frame {
    /// The observation of fish `addr` in this frame, if it was seen.
    pub fn fish(&self, addr: u8) -> Option<&Observation> {
        self.fish.iter().find(|o| o.fish == addr)
    }
}

/// A command for one fish: the transition layer's two inputs (section
/// 3.1.4) or stop.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum Command {
    /// SET_GAIT: frequency nu (Hz) and direction offset X (rad, > 0 turns right).
    Gait {
        /// Frequency nu (Hz).
        nu: f64,
        /// Direction offset X (rad).
        x: f64,
    },
    /// STOP: the fish stops undulating.
    Stop,
}

/// A command to the fish at link address `fish`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Addressed {
    /// The fish's link address.
    pub fish: u8,
    /// The command.
    pub command: Command,
}

/// What the host's link knows about one fish (from acks, heartbeats,
/// FEEDBACK).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FishLink {
    /// The fish's link address.
    pub fish: u8,
    /// Whether the fish is heard.
    pub link_up: bool,
    /// Whether the last command sent was acknowledged as accepted.
    pub last_command_accepted: Option<bool>,
    /// Whether the fish reported its safe state (link loss on its side).
    pub safe: bool,
}

/// The link telemetry the loop gives a controller each cycle.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Telemetry {
    /// One entry per fish of the scenario.
    pub fish: Vec<FishLink>,
}

/// Something a controller reports (task start, roles, success, timeout...),
/// for the summary and the log's event panel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Event {
    /// Time (µs, the frame's clock).
    pub t_us: u64,
    /// Kind, e.g. "task_start", "initiator", "follower", "free_rider",
    /// "success", "timeout", "waypoint".
    pub kind: String,
    /// The fish concerned, if one.
    pub fish: Option<u8>,
    /// Human-readable text.
    pub text: String,
}

/// Whether a controller wants to go on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Progress {
    /// Keep running.
    Running,
    /// The experiment is over (the loop stops every fish and ends).
    Done,
}

/// A host controller: a behaviour that sees only camera frames and link
/// telemetry and emits commands to fish addresses. The real-time loop, the
/// simulator and tests all drive controllers through this trait; a lab adds
/// its own behaviour by implementing it.
pub trait Controller: Send {
    /// A short name (for logs).
    fn name(&self) -> &'static str;
    /// One cycle: the newest camera frame and the link's state in, commands
    /// (at most one per fish; the loop rate-limits and deduplicates) out.
    /// Must not block; must not panic on any frame (fish missing, NaN-free
    /// poses are guaranteed by the pose sources).
    fn step(&mut self, frame: &Frame, link: &Telemetry, out: &mut Vec<Addressed>) -> Progress;
    /// Events since the last call (drained).
    fn take_events(&mut self) -> Vec<Event>;
    /// The controller's results so far, as JSON (per fish and per task).
    fn summary(&self) -> serde_json::Value;
}
