//! What `shoal robot --log FILE` writes and `--live [ADDR]` serves: the
//! virtual robot's own view of itself (issue 13, docs/foxglove.md), through
//! Foxglove's SDK. One [`foxglove::Context`] feeds both sinks.
//!
//! | topic | encoding, schema | what |
//! |---|---|---|
//! | `/robot/state` | JSON, `shoal.robot.State` | every control tick: mode, command in force, CPG frequency and phase, joint angles and amplitudes, link up, coupling |
//! | `/robot/link` | JSON, `shoal.robot.Link` | once a second and at the end: the session's and the decoder's counters |
//! | `/scene` | protobuf, `foxglove.SceneUpdate` | at most 25 times a second: the body (head, three links, fin) posed from the joint angles in the robot's own frame `robot` |
//! | `/events` | protobuf, `foxglove.Log` | mode changes, link lost and regained |
//!
//! Log times are the robot's clock (µs since `shoal robot` started, as ns).
//! A file log ends its open chunk and is flushed every 0.5 s of that clock,
//! so a SIGKILL loses at most the last half second; SIGINT and SIGTERM
//! close it.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::sync::Arc;

use foxglove::messages::{
    Color, LinePrimitive, Log, Point3, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive,
    Timestamp, Vector3, line_primitive, log,
};
use foxglove::{Channel, Context, McapWriteOptions, McapWriterHandle};
use schemars::JsonSchema;
use serde::Serialize;
use shoal_fish::serve::Snapshot;
use shoal_fish::{Mode, Status};
use shoal_link::live::{LiveAddr, LiveServer};
use shoal_link::mcap_log::{PROFILE, Time, json_channel};

use super::{CliError, CliResult};

/// `/robot/state`: the robot after one control tick.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct RobotState {
    /// The robot's clock.
    pub timestamp: Time,
    /// Idle, swim or safe.
    pub mode: String,
    /// Commanded frequency nu in force, Hz.
    pub cmd_nu: f64,
    /// Commanded direction offset X in force, rad.
    pub cmd_x: f64,
    /// Measured frequency phi_1' / 2 pi, Hz.
    pub nu: f64,
    /// First-joint phase phi_1, rad.
    pub phase: f64,
    /// Joint angles theta_1..3 (the servo targets), rad.
    pub theta: [f64; 3],
    /// Amplitude states r_1..3, rad.
    pub r: [f64; 3],
    /// Whether the host is heard.
    pub host_link_up: bool,
    /// The formation coupling's correction of joint 1's phase velocity, rad/s.
    pub coupling: f64,
    /// Neighbours whose phase entered the last coupling term.
    pub neighbours_heard: u8,
    /// Control ticks too late to catch up.
    pub overruns: u32,
}

/// `/robot/link`: the link's counters.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct RobotLink {
    /// The robot's clock.
    pub timestamp: Time,
    /// Frames accepted from the host.
    pub host_frames: u32,
    /// Duplicates dropped.
    pub duplicates: u32,
    /// Host sequence numbers skipped.
    pub gaps: u32,
    /// Host frames out of order within the window.
    pub late: u32,
    /// Host restarts recognised.
    pub host_restarts: u32,
    /// Commands applied.
    pub commands: u32,
    /// PHASE frames accepted from neighbours.
    pub phases: u32,
    /// Times the host was lost (safe state entered).
    pub link_losses: u32,
    /// Packets queued for transmission.
    pub tx_packets: u32,
    /// Packets dropped (outgoing queue full).
    pub tx_dropped: u32,
    /// Bytes fed to the decoder.
    pub rx_bytes: u32,
    /// Frames the decoder accepted.
    pub rx_frames: u32,
    /// Frames the decoder dropped (any reason).
    pub rx_dropped: u32,
    /// Time since the host was last heard, s (null: never).
    pub host_silent_s: Option<f64>,
}

/// The body drawn in the scene (m): head (nose to joint 1), links 1..3,
/// fin chord; the simulator's default robot (`shoal_sim2d::BodyParams`).
struct Body {
    head: f64,
    links: [f64; 3],
    fin: f64,
}

impl Body {
    fn default_robot() -> Self {
        let b = shoal_sim2d::BodyParams::default();
        Self {
            head: b.head_length,
            links: b.link_lengths,
            fin: b.fin_chord,
        }
    }

    /// Nose, joints 1..3, fin root and trailing edge in the robot's frame
    /// (joint 1 at the origin, the head along +x; a positive joint angle
    /// turns the rest of the body counter-clockwise seen from above).
    fn outline(&self, theta: [f64; 3]) -> [[f64; 2]; 6] {
        let mut p = [[0.0; 2]; 6];
        p[0] = [self.head, 0.0];
        let mut dir = std::f64::consts::PI;
        let mut at = [0.0, 0.0];
        p[1] = at;
        let lengths = [self.links[0], self.links[1], self.links[2], self.fin];
        for (k, len) in lengths.iter().enumerate() {
            if k < 3 {
                dir += theta[k];
            }
            at = [at[0] + len * dir.cos(), at[1] + len * dir.sin()];
            p[k + 2] = at;
        }
        p
    }
}

/// Flush period of a file log (robot clock, ns).
const FLUSH_NS: u64 = 500_000_000;
/// Shortest interval between two scenes (ns): 25 Hz.
const SCENE_NS: u64 = 40_000_000;
/// Link counters every (ns).
const LINK_NS: u64 = 1_000_000_000;

/// The robot's channels into an MCAP file, a live view, or both.
pub struct RobotLog {
    /// Keeps the channels' context alive.
    _ctx: Arc<Context>,
    mcap: Option<(String, McapWriterHandle<BufWriter<File>>)>,
    live: Option<LiveServer>,
    state: Channel<RobotState>,
    link: Channel<RobotLink>,
    scene: Channel<SceneUpdate>,
    events: Channel<Log>,
    body: Body,
    id: u8,
    next_flush: u64,
    next_scene: u64,
    next_link: u64,
    link_up: Option<bool>,
    failed: Option<String>,
}

fn fox(path: &str, e: foxglove::FoxgloveError) -> CliError {
    CliError::Core(format!("{path}: MCAP log: {e}"))
}

fn stamp(t: u64) -> Option<Timestamp> {
    Some(shoal_link::mcap_log::stamp(t))
}

fn pt(p: [f64; 2]) -> Point3 {
    Point3 {
        x: p[0],
        y: p[1],
        z: 0.0,
    }
}

impl RobotLog {
    /// Opens the log file (`path`, if any; created now, so a path that
    /// cannot be written fails before the port is touched) and starts the
    /// live view (`live`, if any).
    pub fn new(path: Option<&str>, live: Option<&LiveAddr>, id: u8, epoch: u8) -> CliResult<Self> {
        let ctx = Context::new();
        let mcap = match path {
            Some(p) => {
                let f = File::create(p).map_err(|e| CliError::io(p, e))?;
                let w = ctx
                    .mcap_writer_with_options(McapWriteOptions::default().profile(PROFILE))
                    .create(BufWriter::new(f))
                    .map_err(|e| fox(p, e))?;
                let meta: BTreeMap<String, String> = [
                    ("program".to_string(), "shoal robot".to_string()),
                    ("robot".to_string(), id.to_string()),
                    ("epoch".to_string(), epoch.to_string()),
                    (
                        "shoal_version".to_string(),
                        env!("CARGO_PKG_VERSION").to_string(),
                    ),
                ]
                .into_iter()
                .collect();
                w.write_metadata("shoal", meta).map_err(|e| fox(p, e))?;
                Some((p.to_string(), w))
            }
            None => None,
        };
        let live = match live {
            Some(a) => match LiveServer::start(&ctx, a, &format!("shoal robot {id}")) {
                Ok(l) => Some(l),
                Err(e) => {
                    if let Some(p) = path {
                        let _ = std::fs::remove_file(p);
                    }
                    return Err(CliError::Usage(e.to_string()));
                }
            },
            None => None,
        };
        Ok(Self {
            state: json_channel(&ctx, "/robot/state", "shoal.robot.State"),
            link: json_channel(&ctx, "/robot/link", "shoal.robot.Link"),
            scene: ctx.channel_builder("/scene").build(),
            events: ctx.channel_builder("/events").build(),
            _ctx: ctx,
            mcap,
            live,
            body: Body::default_robot(),
            id,
            next_flush: FLUSH_NS,
            next_scene: 0,
            next_link: 0,
            link_up: None,
            failed: None,
        })
    }

    /// The live view's port, if serving.
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(LiveServer::port)
    }

    /// A mode change at `t_ms`.
    pub fn mode(&mut self, t_ms: u64, mode: Mode) {
        let t = t_ms.saturating_mul(1_000_000);
        self.event(t, log::Level::Info, format!("mode {}", mode.name()));
    }

    fn event(&self, t: u64, level: log::Level, message: String) {
        self.events.log_with_time(
            &Log {
                timestamp: stamp(t),
                level: level as i32,
                message,
                name: format!("robot {}", self.id),
                file: String::new(),
                line: 0,
            },
            t,
        );
    }

    /// Logs a tick's snapshot; a failed flush is kept for [`Self::finish`]
    /// (the robot goes on swimming).
    pub fn tick(&mut self, snap: &Snapshot<f64>) {
        let t = snap.now_us.saturating_mul(1000);
        let s = &snap.status;
        self.state.log_with_time(&state(t, s), t);
        if self.link_up != Some(s.host_link_up) {
            if self.link_up.is_some() {
                let (level, what) = if s.host_link_up {
                    (log::Level::Info, "host heard again")
                } else {
                    (log::Level::Warning, "host lost")
                };
                self.event(t, level, what.into());
            }
            self.link_up = Some(s.host_link_up);
        }
        if t >= self.next_scene {
            self.scene.log_with_time(&self.scene_of(t, s), t);
            self.next_scene = t + SCENE_NS;
        }
        if t >= self.next_link {
            self.link.log_with_time(&link(t, snap), t);
            self.next_link = t + LINK_NS;
        }
        if let Some(live) = &self.live {
            live.broadcast_time(t);
        }
        if t >= self.next_flush {
            if let Some((p, w)) = &self.mcap
                && let Err(e) = w.flush()
                && self.failed.is_none()
            {
                self.failed = Some(format!("{p}: MCAP log: {e}"));
            }
            self.next_flush = t + FLUSH_NS;
        }
    }

    /// The last counters, closes the file, stops the live view.
    pub fn finish(mut self, last: &Snapshot<f64>) -> CliResult {
        let t = last.now_us.saturating_mul(1000);
        self.link.log_with_time(&link(t, last), t);
        if let Some(live) = self.live.take() {
            live.stop();
        }
        if let Some((p, w)) = self.mcap.take() {
            let mut w = w.close().map_err(|e| fox(&p, e))?;
            std::io::Write::flush(&mut w).map_err(|e| CliError::io(p.clone(), e))?;
        }
        match self.failed {
            Some(e) => Err(CliError::Core(e)),
            None => Ok(()),
        }
    }

    fn scene_of(&self, t: u64, s: &Status<f64>) -> SceneUpdate {
        let o = self.body.outline(s.theta);
        let colour = match s.mode {
            Mode::Safe => Color {
                r: 0.84,
                g: 0.15,
                b: 0.16,
                a: 1.0,
            },
            _ => Color {
                r: 0.12,
                g: 0.47,
                b: 0.71,
                a: 1.0,
            },
        };
        let line = |points: Vec<Point3>, thickness: f64| LinePrimitive {
            r#type: line_primitive::Type::LineStrip as i32,
            pose: Some(Pose {
                position: Some(Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                }),
                orientation: Some(Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                }),
            }),
            thickness,
            scale_invariant: false,
            points,
            color: Some(colour),
            ..Default::default()
        };
        let mut e = SceneEntity {
            timestamp: stamp(t),
            frame_id: "robot".into(),
            id: format!("robot_{}", self.id),
            ..Default::default()
        };
        e.lines.push(line(vec![pt(o[0]), pt(o[1])], 0.04));
        e.lines
            .push(line(vec![pt(o[1]), pt(o[2]), pt(o[3]), pt(o[4])], 0.02));
        e.lines.push(line(vec![pt(o[4]), pt(o[5])], 0.01));
        for p in &o[1..4] {
            e.spheres.push(SpherePrimitive {
                pose: Some(Pose {
                    position: Some(Vector3 {
                        x: p[0],
                        y: p[1],
                        z: 0.0,
                    }),
                    orientation: Some(Quaternion {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: 1.0,
                    }),
                }),
                size: Some(Vector3 {
                    x: 0.025,
                    y: 0.025,
                    z: 0.025,
                }),
                color: Some(Color {
                    r: 0.1,
                    g: 0.1,
                    b: 0.1,
                    a: 1.0,
                }),
            });
        }
        SceneUpdate {
            deletions: vec![],
            entities: vec![e],
        }
    }
}

fn state(t: u64, s: &Status<f64>) -> RobotState {
    RobotState {
        timestamp: Time::from_ns(t),
        mode: s.mode.name().into(),
        cmd_nu: s.cmd_nu,
        cmd_x: s.cmd_x,
        nu: s.nu,
        phase: s.phase,
        theta: s.theta,
        r: s.r,
        host_link_up: s.host_link_up,
        coupling: s.coupling,
        neighbours_heard: s.neighbours_heard,
        overruns: s.overruns,
    }
}

fn link(t: u64, snap: &Snapshot<f64>) -> RobotLink {
    let l = &snap.status.link;
    let d = &snap.status.decoder;
    RobotLink {
        timestamp: Time::from_ns(t),
        host_frames: l.host_frames,
        duplicates: l.duplicates,
        gaps: l.gaps,
        late: l.late,
        host_restarts: l.host_restarts,
        commands: l.commands,
        phases: l.phases,
        link_losses: l.link_losses,
        tx_packets: l.tx_packets,
        tx_dropped: l.tx_dropped,
        rx_bytes: d.bytes,
        rx_frames: d.frames,
        rx_dropped: d.errors(),
        host_silent_s: snap
            .host_last_heard_us
            .map(|h| snap.now_us.saturating_sub(h) as f64 * 1e-6),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_body_lies_along_minus_x() {
        let b = Body::default_robot();
        let o = b.outline([0.0; 3]);
        assert_eq!(o[0], [b.head, 0.0]);
        let total = b.links.iter().sum::<f64>() + b.fin;
        assert!((o[5][0] + total).abs() < 1e-12 && o[5][1].abs() < 1e-12);
    }

    #[test]
    fn a_bent_joint_turns_the_rest_of_the_body() {
        let b = Body::default_robot();
        let q = std::f64::consts::FRAC_PI_2;
        let o = b.outline([q, 0.0, 0.0]);
        // Link 1 points along -y after a quarter turn counter-clockwise
        // from -x, and the rest follows it.
        assert!((o[2][0]).abs() < 1e-12 && (o[2][1] + b.links[0]).abs() < 1e-12);
        assert!((o[5][0]).abs() < 1e-12);
    }
}
