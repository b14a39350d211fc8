//! What a run produces: the frames, camera observations, events and task
//! records that the log ([`crate::log`]), the render ([`crate::render`])
//! and the summary are made from, and the [`Monitor`] that sees the run as
//! it grows.

use serde::Serialize;

use crate::camera::Observation;
use crate::fleet::{Fleet, LinkSummary};
use crate::hydro::V2;
use crate::world::{ObstacleParams, Pose2, TankParams, World};

/// The state of one fish in a logged frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FishFrame {
    /// Head pose (joint 1 point, head heading).
    pub pose: Pose2,
    /// Centre of mass.
    pub com: V2,
    /// Body outline: nose, joints 1-3, fin root, trailing edge.
    pub outline: [V2; 6],
    /// Measured joint angles, rad.
    pub joints: [f64; 3],
    /// Servo targets theta_i (the controller's CPG output), rad.
    pub targets: [f64; 3],
    /// The controller's CPG phases, rad (shoal-fish wraps them by multiples
    /// of 2 pi only beyond 1e5 rad).
    pub phases: [f64; 3],
    /// The (nu, X) command the fish has in force ((0, 0) when stopped).
    pub command: (f64, f64),
    /// The on-board heading hold, if set: (heading error psi_ref - psi as
    /// the fish computes it from its sensor, wrapped to [-pi, pi); the
    /// steering offset X it applied in its last tick), rad.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading: Option<(f64, f64)>,
}

/// The heading hold's (error, steering offset) of a controller, if set.
pub(crate) fn heading_of(c: &crate::board::Controller) -> Option<(f64, f64)> {
    let s = c.status();
    s.heading_hold.then_some((s.heading_error, s.steer_x))
}

/// One logged frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Time, s.
    pub t: f64,
    /// Every fish.
    pub fish: Vec<FishFrame>,
    /// Obstacle pose, if any.
    pub obstacle: Option<Pose2>,
}

/// Something that happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    /// Time, s.
    pub t: f64,
    /// Kind: "command", "initiator", "follower", "free_rider", "success", "failure", "task".
    pub kind: String,
    /// The fish concerned, if any.
    pub fish: Option<usize>,
    /// Human-readable text.
    pub text: String,
}

/// One obstacle task (section 6.3.3).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskRecord {
    /// Task index.
    pub index: usize,
    /// Initiator (None in fixed-pusher mode or if nobody initiated).
    pub initiator: Option<usize>,
    /// Number of C-players.
    pub n_c: usize,
    /// Number of bold fish (s > 0.7) at the start of the task.
    pub n_b: usize,
    /// Whether the obstacle was removed within the time limit.
    pub success: bool,
    /// Task time, s (the time limit on failure).
    pub time: f64,
    /// Personalities after the task.
    pub personalities: Vec<f64>,
}

/// The summary printed by the CLI (`--json`): fields not relevant to a kind
/// are omitted.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct Summary {
    /// Scenario kind.
    pub kind: String,
    /// Master seed.
    pub seed: u64,
    /// Simulated time, s.
    pub sim_time_s: f64,
    /// Physics steps.
    pub steps: u64,
    /// Steady speed of the centre of mass along its beat-averaged path, cm/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub speed_cm_s: Option<f64>,
    /// Mean speed seen by the camera over the same interval, cm/s.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera_speed_cm_s: Option<f64>,
    /// Radius of the circle fitted to the centre of mass, cm (turn).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub radius_cm: Option<f64>,
    /// Mean yaw rate, rad/s (negative: turning right).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yaw_rate_rad_s: Option<f64>,
    /// Mean number of C-players per task (Table 6.3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_n_c: Option<f64>,
    /// Mean number of bold fish per task (Table 6.3).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_n_b: Option<f64>,
    /// Fraction of tasks succeeded.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub success_rate: Option<f64>,
    /// Mean task time, s (failures count as the time limit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_task_time_s: Option<f64>,
    /// Number of tasks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tasks: Option<usize>,
    /// Final personalities.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub personalities: Option<Vec<f64>>,
    /// What the link between the host and the fish did (commands, frames,
    /// air time).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub link: Option<LinkSummary>,
    /// The run was ended early by its monitor ([`Flow::Stop`], e.g. Ctrl-C);
    /// the other fields cover the time simulated.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub interrupted: bool,
    /// Energy per fish over the accounting interval (runs with `[energy]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub energy: Option<Vec<crate::energy::FishEnergy>>,
    /// The phase-matching sweep's result (`kind = "phase_matching"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub phase_matching: Option<crate::phase_matching::PhaseMatchingSummary>,
    /// The formation energy comparison's result (`kind =
    /// "formation_energy"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub formation_energy: Option<crate::formation_energy::FormationEnergySummary>,
    /// The formation scenario's results (flattened: `max_antiphase_error`,
    /// `sync_time`, `radio`, ...).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub formation: Option<FormationSummary>,
    /// The on-board heading hold's result (`[heading]` runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading: Option<crate::heading::HeadingSummary>,
    /// The mixed shoal's results (fish agents and robots, `kind = "shoal"`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shoal: Option<crate::agents::tank::ShoalSummary>,
}

/// Everything a run produces.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunOutput {
    /// The summary.
    pub summary: Summary,
    /// Logged frames (every `log_period`).
    pub frames: Vec<Frame>,
    /// Camera observations (every camera period).
    pub camera: Vec<Observation>,
    /// Events.
    pub events: Vec<Event>,
    /// Obstacle tasks.
    pub tasks: Vec<TaskRecord>,
    /// The tank, if any.
    pub tank: Option<TankParams>,
    /// The obstacle and its initial pose, if any.
    pub obstacle: Option<(ObstacleParams, Pose2)>,
    /// Per-frame formation data (formation scenario).
    pub formation: Option<FormationRecord>,
    /// The commands the host transmitted (time ns, packet), for the log's
    /// `/link/tx`.
    #[serde(skip)]
    pub link_tx: Vec<(u64, shoal_link::Packet)>,
    /// The host controller's own summary (`shoal_control::Controller::summary`,
    /// what `shoal control --json` reports as `controller`): obstacle and
    /// formation runs, which run shoal-control's controllers.
    pub controller: Option<serde_json::Value>,
    /// Every fish's energy at every frame (runs with `[energy]`), for the
    /// log's `/fish_i/energy`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub energy: Option<crate::energy::EnergyRecord>,
    /// The fish agents of every frame (mixed-shoal runs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub agents: Option<crate::agents::tank::AgentRecord>,
}

impl RunOutput {
    /// An output with nothing recorded yet, for a run in `tank` (if any).
    pub fn empty(tank: Option<TankParams>) -> Self {
        Self {
            summary: Summary::default(),
            frames: Vec::new(),
            camera: Vec::new(),
            events: Vec::new(),
            tasks: Vec::new(),
            tank,
            obstacle: None,
            formation: None,
            link_tx: Vec::new(),
            controller: None,
            energy: None,
            agents: None,
        }
    }

    /// Records the energy of `world`'s fish at the frame just pushed (when
    /// the run records energy).
    pub(crate) fn sample_energy(&mut self, world: &World) {
        if let Some(e) = self.energy.as_mut() {
            e.sample(world);
        }
    }

    /// Brings `link_tx` up to the frames the fleet has sent (before a
    /// [`Monitor::tick`], so that a log written during the run sees them).
    pub(crate) fn sync_sent(&mut self, fleet: &Fleet) {
        let sent = fleet.sent();
        if let Some(new) = sent.get(self.link_tx.len()..) {
            self.link_tx.extend_from_slice(new);
        }
    }

    /// Adds the fleet's link notes to the events.
    pub(crate) fn take_notes(&mut self, fleet: &mut Fleet) {
        for (t, fish, kind, text) in fleet.take_notes() {
            self.events.push(Event {
                t,
                kind: kind.into(),
                fish,
                text,
            });
        }
    }
}

/// What a [`Monitor`] wants the run to do next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// End the run now (e.g. on Ctrl-C): the run returns what it has, its
    /// summary over the time simulated, with [`Summary::interrupted`] set.
    Stop,
}

/// Receives the run as it goes (progress bars, pacing, a log written while
/// the run goes on, a live view).
pub trait Monitor {
    /// Called after every logged frame with everything recorded so far
    /// (`out.frames.last()` is the frame just taken; the summary is not yet
    /// filled in) and the fraction done.
    fn tick(&mut self, out: &RunOutput, fraction: f64) -> Flow;
}

/// A monitor that does nothing.
pub struct Quiet;

impl Monitor for Quiet {
    fn tick(&mut self, _: &RunOutput, _: f64) -> Flow {
        Flow::Continue
    }
}

pub(crate) fn frame(world: &World, fleet: &Fleet) -> Frame {
    let fish = (0..world.fish().len())
        .filter_map(|i| {
            let f = &world.fish()[i];
            Some(FishFrame {
                pose: world.fish_pose(i)?.0,
                com: world.fish_com(i)?,
                outline: world.fish_outline(i)?,
                joints: f.angles(),
                targets: f.targets(),
                phases: fleet.phases(i),
                command: fleet.command_in_force(i),
                heading: fleet.controller(i).and_then(heading_of),
            })
        })
        .collect();
    Frame {
        t: world.time(),
        fish,
        obstacle: world.obstacle_pose(),
    }
}

/// Radio statistics of a formation run.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct RadioSummary {
    /// PHASE frames the fish broadcast.
    pub frames_sent: u64,
    /// PHASE frames decoded by the fish (CRC good; every frame reaches
    /// every other fish).
    pub frames_received: u64,
    /// PHASE frames the controllers took from their neighbours (the inputs
    /// of the coupling).
    pub phases_used: u64,
    /// (write, receiver) deliveries on the channel, all traffic (commands,
    /// ACKs, heartbeats, PHASE; the host is a receiver too).
    pub deliveries: u64,
    /// Deliveries lost on the air, all traffic.
    pub deliveries_lost: u64,
    /// Frames the fish's decoders dropped (CRC, COBS, length...), all traffic.
    pub frames_corrupt: u64,
    /// Bits flipped on the air, all traffic.
    pub bits_flipped: u64,
    /// Bytes of the PHASE frames.
    pub bytes_sent: u64,
    /// Fraction of the air time used by the PHASE frames (the whole
    /// channel's is the summary's `link.utilization`).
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
