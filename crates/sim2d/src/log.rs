//! The MCAP log of a run, written by Foxglove's own SDK (the `foxglove`
//! crate) so that Foxglove reads every channel (issue 13, docs/foxglove.md).
//!
//! Encoding: the `foxglove.*` well-known messages are the SDK's own
//! protobuf types (`foxglove::messages`), whose schemas (FileDescriptorSets)
//! the SDK ships; the project's own messages are JSON with JSON schemas that
//! schemars derives from the Rust types below (draft-07, definitions
//! inlined by the SDK). No schema is written by hand.
//!
//! Channels: `/tf` (foxglove.FrameTransform, `tank` -> `fish_i`), `/scene`
//! (foxglove.SceneUpdate: tank walls and divider, the obstacle as a cube,
//! each fish's body posed from its joint angles, trails, the camera's
//! observations), `/events` (foxglove.Log, warnings for `timeout` and
//! `warning`), `/obstacle` (foxglove.PosesInFrame), `/agents`
//! (foxglove.PosesInFrame: the fish agents of a mixed shoal, one pose per
//! agent, in mixed-shoal runs only), and JSON channels
//! `/fish_i/state` ([`FishState`]), `/fish_i/camera` ([`CameraObservation`]),
//! `/formation/phases` ([`FormationPhases`], formation runs),
//! `/fish_i/energy` ([`FishEnergyState`], runs with `[energy]`) and `/link/tx`
//! ([`LinkPacket`]: every command frame the host put on the radio).
//!
//! Every message is logged at its simulated time (log time = publish time),
//! each log has its own [`foxglove::Context`], and the file carries a
//! metadata record `shoal` (scenario kind, seed, version): the same run
//! gives the same bytes.

use std::collections::BTreeMap;
use std::io::{Seek, Write};
use std::sync::Arc;

use foxglove::messages::{
    ArrowPrimitive, Color, CubePrimitive, FrameTransform, KeyValuePair, LinePrimitive, Log, Point3,
    Pose, PosesInFrame, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp, Vector3,
    line_primitive, log,
};
use foxglove::{Channel, Context, McapWriteOptions};
use schemars::JsonSchema;
use serde::Serialize;

pub use shoal_link::mcap_log::{LinkPacket, Time};
use shoal_link::mcap_log::{PACKET_SCHEMA_NAME, json_channel};

use crate::error::SimError;
use crate::output::{FishFrame, RunOutput};

/// The MCAP profile of the simulator's logs (the project's one profile,
/// [`shoal_link::mcap_log::PROFILE`]).
pub use shoal_link::mcap_log::PROFILE;

/// `/fish_i/state`: one fish at a logged frame.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct FishState {
    /// Simulated time.
    pub timestamp: Time,
    /// Fish index.
    pub fish: usize,
    /// Head pose: x, m.
    pub x: f64,
    /// Head pose: y, m.
    pub y: f64,
    /// Head heading, rad.
    pub heading: f64,
    /// Measured joint angles, rad.
    pub joints: [f64; 3],
    /// Servo targets (the CPG's output), rad.
    pub targets: [f64; 3],
    /// CPG phases, rad.
    pub phases: [f64; 3],
    /// Commanded speed input nu of the command in force.
    pub nu: f64,
    /// Commanded direction input X of the command in force.
    pub direction: f64,
    /// Centre of mass, m.
    pub com: [f64; 2],
    /// The on-board heading hold's heading error psi_ref - psi (rad, as
    /// the fish computes it), only while a hold is set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub heading_error: Option<f64>,
    /// The steering offset X the heading hold applied (rad), only while a
    /// hold is set.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steer_x: Option<f64>,
}

/// `/fish_i/camera`: one overhead-camera observation (with its noise).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct CameraObservation {
    /// Simulated time of the camera frame.
    pub timestamp: Time,
    /// Fish index.
    pub fish: usize,
    /// Observed head x, m.
    pub x: f64,
    /// Observed head y, m.
    pub y: f64,
    /// Observed heading, rad.
    pub heading: f64,
    /// Speed from differenced observed positions, m/s.
    pub speed: f64,
    /// Observation minus true head position, m (x, y), when a logged frame
    /// falls on the camera frame; null otherwise.
    pub position_error: Option<[f64; 2]>,
    /// Observed minus true heading, rad (wrapped to [-pi, pi)), when a
    /// logged frame falls on the camera frame; null otherwise.
    pub heading_error: Option<f64>,
}

/// `/fish_i/energy`: one fish's servo power and work at a logged frame
/// (runs with `[energy]`, issue 18; `P_j = tau_j theta_j'`, docs/wake.md).
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct FishEnergyState {
    /// Simulated time.
    pub timestamp: Time,
    /// Fish index.
    pub fish: usize,
    /// Each servo's mechanical power at the frame's step, W.
    pub power: [f64; 3],
    /// Total power of the three servos at the frame's step, W.
    pub total_power: f64,
    /// Mean total power since the previous frame, W.
    pub mean_power: f64,
    /// Net work of each servo since the start, J.
    pub work: [f64; 3],
    /// Positive work of each servo since the start, J.
    pub positive_work: [f64; 3],
}

/// `/formation/phases`: the formation's phases at a logged frame.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct FormationPhases {
    /// Simulated time.
    pub timestamp: Time,
    /// Every fish's first-joint CPG phase, rad.
    pub phases: Vec<f64>,
    /// Neighbour pairs (i < j).
    pub pairs: Vec<[usize; 2]>,
    /// (phi_i1 - phi_j1) mod 2 pi per pair, rad (antiphase: pi).
    pub differences: Vec<f64>,
    /// Max over pairs of the antiphase error, rad.
    pub max_error: f64,
}

fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}

fn stamp(t: u64) -> Option<Timestamp> {
    Some(shoal_link::mcap_log::stamp(t))
}

fn fox(e: foxglove::FoxgloveError) -> SimError {
    SimError::Log(e)
}

fn rgba(r: f64, g: f64, b: f64, a: f64) -> Option<Color> {
    Some(Color { r, g, b, a })
}

fn colour(i: usize, a: f64) -> Option<Color> {
    const C: [[f64; 3]; 8] = [
        [0.12, 0.47, 0.71],
        [1.0, 0.5, 0.05],
        [0.17, 0.63, 0.17],
        [0.84, 0.15, 0.16],
        [0.58, 0.4, 0.74],
        [0.55, 0.34, 0.29],
        [0.89, 0.47, 0.76],
        [0.09, 0.75, 0.81],
    ];
    let c = C[i % C.len()];
    rgba(c[0], c[1], c[2], a)
}

fn pt(p: [f64; 2]) -> Point3 {
    Point3 {
        x: p[0],
        y: p[1],
        z: 0.0,
    }
}

fn v3(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

fn yaw(h: f64) -> Option<Quaternion> {
    Some(Quaternion {
        x: 0.0,
        y: 0.0,
        z: (h / 2.0).sin(),
        w: (h / 2.0).cos(),
    })
}

fn pose(x: f64, y: f64, z: f64, h: f64) -> Option<Pose> {
    Some(Pose {
        position: v3(x, y, z),
        orientation: yaw(h),
    })
}

fn line(
    kind: line_primitive::Type,
    points: Vec<Point3>,
    thickness: f64,
    color: Option<Color>,
) -> LinePrimitive {
    LinePrimitive {
        r#type: kind as i32,
        pose: pose(0.0, 0.0, 0.0, 0.0),
        thickness,
        scale_invariant: false,
        points,
        color,
        ..Default::default()
    }
}

fn entity(t: u64, id: String) -> SceneEntity {
    SceneEntity {
        timestamp: stamp(t),
        frame_id: "tank".into(),
        id,
        ..Default::default()
    }
}

fn kv(key: &str, value: String) -> KeyValuePair {
    KeyValuePair {
        key: key.into(),
        value,
    }
}

use shoal_control::steer::wrap_pi as wrap;

/// Trail length in the scene (frames).
const TRAIL: usize = 250;
/// The trails are rewritten every this many frames (they persist between).
const TRAIL_EVERY: usize = 10;
/// Trail points are every this many frames.
const TRAIL_STRIDE: usize = 5;

/// The channels of one log, all in its own context.
struct Channels {
    tf: Channel<FrameTransform>,
    scene: Channel<SceneUpdate>,
    events: Channel<Log>,
    obstacle: Channel<PosesInFrame>,
    state: Vec<Channel<FishState>>,
    camera: Vec<Channel<CameraObservation>>,
    formation: Channel<FormationPhases>,
    link_tx: Channel<LinkPacket>,
    /// `/fish_i/energy`, only for a run with an energy record (a channel
    /// is created only for the runs that log on it).
    energy: Vec<Channel<FishEnergyState>>,
    /// `/agents` (mixed-shoal runs only, so that other logs are unchanged).
    agents: Option<Channel<PosesInFrame>>,
}

impl Channels {
    fn new(ctx: &Arc<Context>, nfish: usize, energy: bool, agents: bool) -> Self {
        Self {
            agents: agents.then(|| ctx.channel_builder("/agents").build()),
            tf: ctx.channel_builder("/tf").build(),
            scene: ctx.channel_builder("/scene").build(),
            events: ctx.channel_builder("/events").build(),
            obstacle: ctx.channel_builder("/obstacle").build(),
            state: (0..nfish)
                .map(|i| json_channel(ctx, &format!("/fish_{i}/state"), "shoal.sim.FishState"))
                .collect(),
            camera: (0..nfish)
                .map(|i| {
                    json_channel(
                        ctx,
                        &format!("/fish_{i}/camera"),
                        "shoal.sim.CameraObservation",
                    )
                })
                .collect(),
            formation: json_channel(ctx, "/formation/phases", "shoal.sim.FormationPhases"),
            link_tx: json_channel(ctx, "/link/tx", PACKET_SCHEMA_NAME),
            energy: if energy {
                (0..nfish)
                    .map(|i| {
                        json_channel(
                            ctx,
                            &format!("/fish_{i}/energy"),
                            "shoal.sim.FishEnergyState",
                        )
                    })
                    .collect()
            } else {
                Vec::new()
            },
        }
    }
}

/// What a log's `shoal` metadata record says (written first, so that a
/// log cut short still says what it is).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogMeta {
    /// The scenario kind (`swim`, `turn`, `obstacle`, `formation`).
    pub scenario: String,
    /// The master seed.
    pub seed: u64,
}

impl LogMeta {
    /// The metadata of scenario `s`.
    pub fn of(s: &crate::Scenario) -> Self {
        Self {
            scenario: format!("{:?}", s.kind).to_lowercase(),
            seed: s.seed,
        }
    }
}

/// A log file ends its open chunk and is flushed at least once per this
/// much simulated time (ns): a run killed with SIGKILL loses at most the
/// last second of simulated time (less than a second of wall time when the
/// run is at least as fast as real time), and the file's chunks are the
/// same whether it is written during the run or afterwards.
pub const FLUSH_EVERY_NS: u64 = 1_000_000_000;

/// A run's channels while it runs: into an MCAP file (`W`), a live view
/// ([`shoal_link::live::LiveServer`]), or both, from one
/// [`foxglove::Context`] (so both see the same channels and messages).
///
/// Feed it the run as it grows ([`SimLog::advance`], from a
/// [`crate::Monitor`]), then [`SimLog::finish`] with the whole output; or
/// all at once ([`write_mcap`]). Either way the file's bytes are the same:
/// a frame is logged once the next one exists (the events at a frame's time
/// come after it is taken), flushes fall on simulated-time boundaries.
pub struct SimLog<W: Write + Seek + Send + 'static> {
    ctx: Arc<Context>,
    mcap: Option<foxglove::McapWriterHandle<W>>,
    live: Option<shoal_link::live::LiveServer>,
    rec: Option<Recorder>,
    next_flush: u64,
}

/// Where the logging of a run is.
struct Recorder {
    ch: Channels,
    merge: Merge,
    /// The latest camera observation of each fish (for the scene).
    last_obs: Vec<Option<crate::camera::Observation>>,
    /// The next frame to log.
    next_frame: usize,
}

impl<W: Write + Seek + Send + 'static> SimLog<W> {
    /// A log into `mcap` (if any) and the live view `live` (if any), with
    /// its metadata record.
    pub fn new(
        mcap: Option<W>,
        live: Option<&shoal_link::live::LiveAddr>,
        meta: &LogMeta,
    ) -> Result<Self, SimError> {
        let ctx = Context::new();
        let mcap = match mcap {
            Some(w) => {
                let options = McapWriteOptions::default().profile(PROFILE);
                let writer = ctx
                    .mcap_writer_with_options(options)
                    .create(w)
                    .map_err(fox)?;
                let record: BTreeMap<String, String> = [
                    ("scenario".to_string(), meta.scenario.clone()),
                    ("seed".to_string(), meta.seed.to_string()),
                    (
                        "shoal_version".to_string(),
                        env!("CARGO_PKG_VERSION").to_string(),
                    ),
                ]
                .into_iter()
                .collect();
                writer.write_metadata("shoal", record).map_err(fox)?;
                Some(writer)
            }
            None => None,
        };
        let live = match live {
            Some(addr) => Some(
                shoal_link::live::LiveServer::start(&ctx, addr, "shoal sim")
                    .map_err(SimError::Live)?,
            ),
            None => None,
        };
        Ok(Self {
            ctx,
            mcap,
            live,
            rec: None,
            next_flush: FLUSH_EVERY_NS,
        })
    }

    /// The live view's port (the one chosen for port 0), if serving.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(|l| l.port())
    }

    /// Logs every frame of `out` but the latest (and what happened up to
    /// it) not logged yet.
    pub fn advance(&mut self, out: &RunOutput) -> Result<(), SimError> {
        let n = out.frames.len();
        while self.rec.as_ref().map_or(0, |r| r.next_frame) + 1 < n {
            self.log_next(out)?;
        }
        Ok(())
    }

    /// Logs the rest of `out` (the whole run once it has ended, with its
    /// summary), closes the file and stops the live view; returns the
    /// writer.
    pub fn finish(mut self, out: &RunOutput) -> Result<Option<W>, SimError> {
        while self.rec.as_ref().map_or(0, |r| r.next_frame) < out.frames.len() {
            self.log_next(out)?;
        }
        if let Some(rec) = self.rec.as_mut() {
            let next = rec.next_frame;
            rec.merge
                .drain(out, &rec.ch, u64::MAX, next, &mut rec.last_obs)?;
        }
        let w = match self.mcap.take() {
            Some(writer) => {
                let record: BTreeMap<String, String> = [
                    (
                        "simulated_time_s".to_string(),
                        out.summary.sim_time_s.to_string(),
                    ),
                    ("steps".to_string(), out.summary.steps.to_string()),
                    (
                        "interrupted".to_string(),
                        out.summary.interrupted.to_string(),
                    ),
                ]
                .into_iter()
                .collect();
                writer.write_metadata("shoal.end", record).map_err(fox)?;
                Some(writer.close().map_err(fox)?)
            }
            None => None,
        };
        if let Some(live) = self.live.take() {
            live.stop();
        }
        Ok(w)
    }

    /// Logs frame `next_frame` and what happened up to it.
    fn log_next(&mut self, out: &RunOutput) -> Result<(), SimError> {
        let ctx = &self.ctx;
        let rec = self.rec.get_or_insert_with(|| Recorder {
            ch: Channels::new(
                ctx,
                nfish_of(out),
                out.energy.is_some(),
                out.agents.is_some(),
            ),
            merge: Merge::default(),
            last_obs: vec![None; nfish_of(out)],
            next_frame: 0,
        });
        let fi = rec.next_frame;
        let t = ns(out.frames[fi].t);
        rec.merge.drain(out, &rec.ch, t, fi, &mut rec.last_obs)?;
        log_frame(out, &rec.ch, fi, &rec.last_obs);
        rec.next_frame += 1;
        if let Some(live) = &self.live {
            live.broadcast_time(t);
        }
        if t >= self.next_flush {
            if let Some(m) = &self.mcap {
                m.flush().map_err(fox)?;
            }
            self.next_flush = (t / FLUSH_EVERY_NS + 1) * FLUSH_EVERY_NS;
        }
        Ok(())
    }
}

/// Writes the run's MCAP log to any seekable writer (the same bytes as a
/// [`SimLog`] fed during the run).
pub fn write_mcap<W: Write + Seek + Send + 'static>(out: &RunOutput, w: W) -> Result<W, SimError> {
    let meta = LogMeta {
        scenario: out.summary.kind.clone(),
        seed: out.summary.seed,
    };
    let log = SimLog::new(Some(w), None, &meta)?;
    log.finish(out)?
        .ok_or_else(|| SimError::param("mcap", "the log had no writer"))
}

/// Logs frame `fi` of `out`: the transforms, fish states, formation phases,
/// obstacle and scene. The SDK's `log_with_time` returns no error (the SDK
/// reports a failed write through `tracing`); a broken writer fails again,
/// and is reported, on flush or close.
fn log_frame(
    out: &RunOutput,
    ch: &Channels,
    fi: usize,
    last_obs: &[Option<crate::camera::Observation>],
) {
    let f = &out.frames[fi];
    let t = ns(f.t);
    for (i, fish) in f.fish.iter().enumerate() {
        ch.tf.log_with_time(
            &FrameTransform {
                timestamp: stamp(t),
                parent_frame_id: "tank".into(),
                child_frame_id: format!("fish_{i}"),
                translation: v3(fish.pose.x, fish.pose.y, 0.0),
                rotation: yaw(fish.pose.heading),
            },
            t,
        );
        if let Some(c) = ch.state.get(i) {
            c.log_with_time(
                &FishState {
                    timestamp: Time::from_ns(t),
                    fish: i,
                    x: fish.pose.x,
                    y: fish.pose.y,
                    heading: fish.pose.heading,
                    joints: fish.joints,
                    targets: fish.targets,
                    phases: fish.phases,
                    nu: fish.command.0,
                    direction: fish.command.1,
                    com: fish.com,
                    heading_error: fish.heading.map(|h| h.0),
                    steer_x: fish.heading.map(|h| h.1),
                },
                t,
            );
        }
    }
    if let Some(row) = out.energy.as_ref().and_then(|e| e.frames.get(fi)) {
        for (i, e) in row.iter().enumerate() {
            if let Some(c) = ch.energy.get(i) {
                c.log_with_time(
                    &FishEnergyState {
                        timestamp: Time::from_ns(t),
                        fish: i,
                        power: e.power,
                        total_power: e.power.iter().sum(),
                        mean_power: e.mean_power,
                        work: e.work,
                        positive_work: e.positive_work,
                    },
                    t,
                );
            }
        }
    }
    if let Some(rec) = &out.formation
        && fi < rec.errors.len()
    {
        let np = rec.pairs.len();
        ch.formation.log_with_time(
            &FormationPhases {
                timestamp: Time::from_ns(t),
                phases: f.fish.iter().map(|x| x.phases[0]).collect(),
                pairs: rec.pairs.clone(),
                differences: rec.differences[fi * np..(fi + 1) * np].to_vec(),
                max_error: rec.errors[fi],
            },
            t,
        );
    }
    if let Some(p) = f.obstacle {
        ch.obstacle.log_with_time(
            &PosesInFrame {
                timestamp: stamp(t),
                frame_id: "tank".into(),
                poses: pose(p.x, p.y, 0.0, p.heading).into_iter().collect(),
            },
            t,
        );
    }
    if let (Some(c), Some(rec)) = (&ch.agents, &out.agents)
        && let Some(agents) = rec.frames.get(fi)
    {
        c.log_with_time(
            &PosesInFrame {
                timestamp: stamp(t),
                frame_id: "tank".into(),
                poses: agents
                    .iter()
                    .filter_map(|a| pose(a.x, a.y, 0.0, a.heading))
                    .collect(),
            },
            t,
        );
    }
    ch.scene.log_with_time(&scene(out, fi, last_obs), t);
}

/// Where the three event-like streams (events, link frames, camera
/// observations) are: they are merged by time between frames, so that the
/// file is sorted by log time (at equal times: events, link, camera, then
/// the frame).
#[derive(Default)]
struct Merge {
    ev: usize,
    tx: usize,
    cam: usize,
}

impl Merge {
    /// Logs every pending item at or before `until` (ns); `fi` is the next
    /// frame's index.
    fn drain(
        &mut self,
        out: &RunOutput,
        ch: &Channels,
        until: u64,
        fi: usize,
        last_obs: &mut [Option<crate::camera::Observation>],
    ) -> Result<(), SimError> {
        loop {
            let ev = out.events.get(self.ev).map(|e| ns(e.t));
            let tx = out.link_tx.get(self.tx).map(|p| p.0);
            let cam = out.camera.get(self.cam).map(|o| ns(o.t));
            let next = [ev, tx, cam].into_iter().flatten().min();
            match next {
                Some(t) if t <= until => {
                    if ev == Some(t) {
                        log_event(ch, &out.events[self.ev]);
                        self.ev += 1;
                    } else if tx == Some(t) {
                        let (at, p) = &out.link_tx[self.tx];
                        let packet = LinkPacket::new(*at, p)?;
                        ch.link_tx.log_with_time(&packet, *at);
                        self.tx += 1;
                    } else {
                        let o = &out.camera[self.cam];
                        log_observation(out, ch, o, fi);
                        if let Some(s) = last_obs.get_mut(o.fish) {
                            *s = Some(*o);
                        }
                        self.cam += 1;
                    }
                }
                _ => return Ok(()),
            }
        }
    }
}

fn nfish_of(out: &RunOutput) -> usize {
    out.frames.first().map(|f| f.fish.len()).unwrap_or(0)
}

fn log_event(ch: &Channels, e: &crate::output::Event) {
    let level = if e.kind == "timeout" || e.kind == "warning" {
        log::Level::Warning
    } else {
        log::Level::Info
    };
    let t = ns(e.t);
    ch.events.log_with_time(
        &Log {
            timestamp: stamp(t),
            level: level as i32,
            message: e.text.clone(),
            name: match e.fish {
                Some(i) => format!("{} fish_{i}", e.kind),
                None => e.kind.clone(),
            },
            file: String::new(),
            line: 0,
        },
        t,
    );
}

/// Logs observation `o`; `fi` is the first frame not before it (the true
/// pose it is compared with, when at the same time).
fn log_observation(out: &RunOutput, ch: &Channels, o: &crate::camera::Observation, fi: usize) {
    let t = ns(o.t);
    let truth = out
        .frames
        .get(fi)
        .filter(|f| ns(f.t) == t)
        .and_then(|f| f.fish.get(o.fish));
    if let Some(c) = ch.camera.get(o.fish) {
        c.log_with_time(
            &CameraObservation {
                timestamp: Time::from_ns(t),
                fish: o.fish,
                x: o.x,
                y: o.y,
                heading: o.heading,
                speed: o.speed,
                position_error: truth.map(|f| [o.x - f.pose.x, o.y - f.pose.y]),
                heading_error: truth.map(|f| wrap(o.heading - f.pose.heading)),
            },
            t,
        );
    }
}

/// The scene at frame `fi`: tank, obstacle, fish bodies, trails and the
/// latest camera observations.
fn scene(out: &RunOutput, fi: usize, obs: &[Option<crate::camera::Observation>]) -> SceneUpdate {
    let f = &out.frames[fi];
    let t = ns(f.t);
    let mut entities = Vec::new();
    let grey = rgba(0.4, 0.4, 0.4, 1.0);
    if let Some(tank) = &out.tank {
        let (l, w) = (tank.length, tank.width);
        let mut e = entity(t, "tank".into());
        e.lines.push(line(
            line_primitive::Type::LineLoop,
            vec![pt([0.0, 0.0]), pt([l, 0.0]), pt([l, w]), pt([0.0, w])],
            tank.wall,
            grey,
        ));
        if let Some((ob, start)) = &out.obstacle {
            // The divider: two walls either side of the obstacle's gap.
            let wall = (w - ob.length - 0.02) / 2.0;
            let dx = start.x + ob.thickness / 4.0;
            e.lines.push(line(
                line_primitive::Type::LineList,
                vec![
                    pt([dx, 0.0]),
                    pt([dx, wall]),
                    pt([dx, w - wall]),
                    pt([dx, w]),
                ],
                ob.thickness / 2.0,
                grey,
            ));
        }
        e.metadata.push(kv("length_m", l.to_string()));
        e.metadata.push(kv("width_m", w.to_string()));
        entities.push(e);
    }
    if let (Some(p), Some((ob, _))) = (f.obstacle, &out.obstacle) {
        let mut e = entity(t, "obstacle".into());
        e.cubes.push(CubePrimitive {
            pose: pose(p.x, p.y, ob.height / 2.0, p.heading),
            size: v3(ob.thickness, ob.length, ob.height),
            color: rgba(0.55, 0.3, 0.1, 1.0),
        });
        entities.push(e);
    }
    let trail_due = fi.is_multiple_of(TRAIL_EVERY) || fi + 1 == out.frames.len();
    let from = fi.saturating_sub(TRAIL);
    for (i, fish) in f.fish.iter().enumerate() {
        if trail_due {
            let trail: Vec<_> = out.frames[from..=fi]
                .iter()
                .step_by(TRAIL_STRIDE)
                .filter_map(|g| g.fish.get(i).map(|x| pt([x.pose.x, x.pose.y])))
                .collect();
            let mut e = entity(t, format!("fish_{i}_trail"));
            e.lines.push(line(
                line_primitive::Type::LineStrip,
                trail,
                0.005,
                colour(i, 0.5),
            ));
            entities.push(e);
        }
        entities.push(body(t, i, fish));
        if let Some(o) = obs.get(i).copied().flatten() {
            let mut e = entity(t, format!("fish_{i}_camera"));
            e.spheres.push(SpherePrimitive {
                pose: pose(o.x, o.y, 0.02, o.heading),
                size: v3(0.03, 0.03, 0.03),
                color: rgba(1.0, 1.0, 1.0, 0.8),
            });
            e.arrows.push(ArrowPrimitive {
                pose: pose(o.x, o.y, 0.02, o.heading),
                shaft_length: 0.08,
                shaft_diameter: 0.006,
                head_length: 0.03,
                head_diameter: 0.015,
                color: rgba(1.0, 1.0, 1.0, 0.8),
            });
            e.metadata.push(kv("t", o.t.to_string()));
            entities.push(e);
        }
    }
    SceneUpdate {
        deletions: vec![],
        entities,
    }
}

/// One fish's body in the tank frame: the outline (nose, joints 1-3, fin
/// root, trailing edge) as the head, the three links and the fin, spheres
/// at the joints, the joint angles as metadata.
fn body(t: u64, i: usize, fish: &FishFrame) -> SceneEntity {
    let o = fish.outline;
    let mut e = entity(t, format!("fish_{i}"));
    // Head (nose to joint 1), thicker; links (joint 1 to fin root); fin.
    e.lines.push(line(
        line_primitive::Type::LineStrip,
        vec![pt(o[0]), pt(o[1])],
        0.04,
        colour(i, 1.0),
    ));
    e.lines.push(line(
        line_primitive::Type::LineStrip,
        vec![pt(o[1]), pt(o[2]), pt(o[3]), pt(o[4])],
        0.02,
        colour(i, 1.0),
    ));
    e.lines.push(line(
        line_primitive::Type::LineStrip,
        vec![pt(o[4]), pt(o[5])],
        0.01,
        colour(i, 0.7),
    ));
    for p in &o[1..4] {
        e.spheres.push(SpherePrimitive {
            pose: pose(p[0], p[1], 0.0, 0.0),
            size: v3(0.025, 0.025, 0.025),
            color: rgba(0.1, 0.1, 0.1, 1.0),
        });
    }
    for (k, a) in fish.joints.iter().enumerate() {
        e.metadata
            .push(kv(&format!("joint_{}", k + 1), format!("{a:.4}")));
    }
    e.metadata.push(kv("nu", fish.command.0.to_string()));
    e.metadata.push(kv("direction", fish.command.1.to_string()));
    e
}

/// Writes the MCAP log to a file.
pub fn write_mcap_file(out: &RunOutput, path: &str) -> Result<(), SimError> {
    let f = std::fs::File::create(path).map_err(|e| SimError::io(path, e))?;
    let w = std::io::BufWriter::new(f);
    let mut w = write_mcap(out, w)?;
    w.flush().map_err(|e| SimError::io(path, e))?;
    Ok(())
}
