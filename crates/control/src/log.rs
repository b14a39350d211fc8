//! The loop's log: every channel the controller writes is written here and
//! nowhere else, through Foxglove's SDK (`shoal_link::mcap_log`): one
//! [`foxglove::Context`] per log whose sinks are the MCAP file (if any) and
//! the live view (`shoal control --live`, [`ControlLog::serve_live`]), so
//! the live view shows the same channels, schemas and messages as the file.
//!
//! Channels (schema name in brackets; JSON schemas derived by schemars from
//! the Rust types, protobuf schemas the SDK's own):
//!
//! | topic | schema (encoding) | what |
//! |---|---|---|
//! | `/control/frame` | `shoal.control.Frame` (JSON) | every processed camera frame as the controller saw it (the [`Frame`] JSON; [`crate::poses::McapReplay`] replays it) |
//! | `/tf` | `foxglove.FrameTransform` (protobuf) | `tank` → `fish_<address>` and `tank` → `obstacle` per frame |
//! | `/control/commands` | `shoal.control.Commands` (JSON) | the controller's commands of a cycle and what the radio did with them ([`CommandsMessage`]) |
//! | `/control/link_events` | `shoal.control.LinkEvent` (JSON) | link up/lost, acks, failures, restarts, mode changes ([`LinkEventMessage`]) |
//! | `/control/link_state` | `shoal.control.LinkState` (JSON) | every fish's link counters, once a second and at the end ([`LinkStateMessage`]) |
//! | `/control/events` | `shoal.control.Event` (JSON) | the controller's events (task start, roles, success ...) |
//! | `/control/timing` | `shoal.control.CycleTiming` (JSON) | each cycle's jitter, latency, cycle time, overrun |
//! | `/control/report` | `shoal.control.LoopReport` (JSON) | the final report, once |
//! | `/events` | `foxglove.Log` (protobuf) | the loop's, the link's and the controller's events as text |
//!
//! Log times are the loop's clock (ns since its origin); the camera's
//! capture time is inside each frame (`t_us`). A log to a file
//! ([`ControlLog::create`]) is a streaming MCAP (small chunks written
//! whole) flushed at least every [`FLUSH_EVERY`] of loop time, so a
//! process killed hard loses at most the last half second;
//! [`ControlLog::finish`] writes the summary and footer.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Cursor, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use foxglove::messages::{FrameTransform, Log, Quaternion, Vector3};
use foxglove::{Channel, Context, Encode};
use schemars::JsonSchema;
use serde::Serialize;
use shoal_link::live::{LiveAddr, LiveError, LiveServer};
use shoal_link::mcap_log::{Chunking, McapLogger, Time, json_channel, stamp, text_message};

use crate::radio::{FishLinkState, LinkEvent, SendReport};
use crate::rt::{ControlIoError, CycleTiming, LoopReport};
use crate::types::{Addressed, Event, Frame};

/// Topic of the processed camera frames.
pub const FRAME_TOPIC: &str = "/control/frame";
/// Topic of the commands.
pub const COMMANDS_TOPIC: &str = "/control/commands";
/// Topic of the link events.
pub const LINK_EVENTS_TOPIC: &str = "/control/link_events";
/// Topic of the per-fish link state.
pub const LINK_STATE_TOPIC: &str = "/control/link_state";
/// Topic of the controller's events.
pub const CONTROLLER_EVENTS_TOPIC: &str = "/control/events";
/// Topic of the cycle timing.
pub const TIMING_TOPIC: &str = "/control/timing";
/// Topic of the final report.
pub const REPORT_TOPIC: &str = "/control/report";
/// Topic of the human-readable events (foxglove.Log).
pub const LOG_TOPIC: &str = "/events";
/// Topic of the fish and obstacle transforms.
pub const TF_TOPIC: &str = "/tf";

/// A file log is flushed (open chunk ended, file flushed) at least this
/// often, in loop time.
pub const FLUSH_EVERY: Duration = Duration::from_millis(500);

/// `/control/commands`: one cycle's commands and what the radio did with
/// them.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct CommandsMessage {
    /// Loop time of the cycle's send.
    pub timestamp: Time,
    /// Capture time of the frame the commands answer (µs).
    pub frame_t_us: u64,
    /// The commands, as the controller gave them.
    pub commands: Vec<Addressed>,
    /// What the radio did with them.
    #[serde(flatten)]
    pub report: SendReport,
}

/// `/control/link_events`: one link event with its time.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct LinkEventMessage {
    /// Loop time.
    pub timestamp: Time,
    /// The event (`event` names its kind).
    #[serde(flatten)]
    pub event: LinkEvent,
}

/// `/control/link_state`: every fish's link state.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
pub struct LinkStateMessage {
    /// Loop time.
    pub timestamp: Time,
    /// One entry per fish.
    pub fish: Vec<FishLinkState>,
}

/// Where the bytes go.
enum Sink {
    File(BufWriter<File>),
    Memory(Cursor<Vec<u8>>),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(buf),
            Sink::Memory(m) => m.write(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Memory(m) => m.flush(),
        }
    }
}

impl Seek for Sink {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        match self {
            Sink::File(f) => f.seek(pos),
            Sink::Memory(m) => m.seek(pos),
        }
    }
}

/// The channels of one log, all in its context.
struct Channels {
    frame: Channel<Frame>,
    tf: Channel<FrameTransform>,
    commands: Channel<CommandsMessage>,
    link_events: Channel<LinkEventMessage>,
    link_state: Channel<LinkStateMessage>,
    events: Channel<Event>,
    timing: Channel<CycleTiming>,
    report: Channel<LoopReport>,
    log: Channel<Log>,
}

impl Channels {
    fn new(ctx: &Arc<Context>) -> Self {
        Channels {
            frame: json_channel(ctx, FRAME_TOPIC, "shoal.control.Frame"),
            tf: ctx.channel_builder(TF_TOPIC).build(),
            commands: json_channel(ctx, COMMANDS_TOPIC, "shoal.control.Commands"),
            link_events: json_channel(ctx, LINK_EVENTS_TOPIC, "shoal.control.LinkEvent"),
            link_state: json_channel(ctx, LINK_STATE_TOPIC, "shoal.control.LinkState"),
            events: json_channel(ctx, CONTROLLER_EVENTS_TOPIC, "shoal.control.Event"),
            timing: json_channel(ctx, TIMING_TOPIC, "shoal.control.CycleTiming"),
            report: json_channel(ctx, REPORT_TOPIC, "shoal.control.LoopReport"),
            log: ctx.channel_builder(LOG_TOPIC).build(),
        }
    }
}

/// The loop's log; see the module documentation for its channels.
pub struct ControlLog {
    ctx: Arc<Context>,
    ch: Channels,
    /// The MCAP sink, while open (none for a log without a file).
    mcap: Option<McapLogger<Sink>>,
    /// The file's path (a file log).
    path: Option<PathBuf>,
    live: Option<LiveServer>,
    finished: bool,
    closed: Option<Sink>,
    messages: u64,
    last_flush: Option<Duration>,
}

fn log_err(e: shoal_link::Error) -> ControlIoError {
    ControlIoError::Log(e.to_string())
}

fn ns(t: Duration) -> u64 {
    u64::try_from(t.as_nanos()).unwrap_or(u64::MAX)
}

fn planar(t_ns: u64, child: String, x: f64, y: f64, heading: f64) -> FrameTransform {
    let h = 0.5 * heading;
    FrameTransform {
        timestamp: Some(stamp(t_ns)),
        parent_frame_id: "tank".into(),
        child_frame_id: child,
        translation: Some(Vector3 { x, y, z: 0.0 }),
        rotation: Some(Quaternion {
            x: 0.0,
            y: 0.0,
            z: h.sin(),
            w: h.cos(),
        }),
    }
}

impl ControlLog {
    /// Creates (truncates) an MCAP file at `path`: a streaming log, flushed
    /// at least every [`FLUSH_EVERY`] of loop time.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, ControlIoError> {
        let p = path.as_ref();
        let f = File::create(p).map_err(|e| ControlIoError::Open {
            what: "log file",
            path: p.display().to_string(),
            message: e.to_string(),
        })?;
        let mut log = Self::start(Some((Sink::File(BufWriter::new(f)), Chunking::Streaming)))?;
        log.path = Some(p.to_path_buf());
        Ok(log)
    }

    /// A log kept in memory ([`ControlLog::into_bytes`] after the run).
    pub fn in_memory() -> Result<Self, ControlIoError> {
        Self::start(Some((
            Sink::Memory(Cursor::new(Vec::new())),
            Chunking::Whole,
        )))
    }

    /// A log without a file: the channels and their context only, for a
    /// live view ([`ControlLog::serve_live`]) of a run that is not recorded.
    pub fn without_file() -> Self {
        let ctx = Context::new();
        ControlLog {
            ch: Channels::new(&ctx),
            ctx,
            mcap: None,
            path: None,
            live: None,
            finished: false,
            closed: None,
            messages: 0,
            last_flush: None,
        }
    }

    fn start(sink: Option<(Sink, Chunking)>) -> Result<Self, ControlIoError> {
        let mut log = Self::without_file();
        if let Some((sink, chunking)) = sink {
            let l = McapLogger::with_context(&log.ctx, sink, chunking).map_err(log_err)?;
            let meta: BTreeMap<String, String> = [(
                "shoal_version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            )]
            .into_iter()
            .collect();
            l.write_metadata("shoal", meta).map_err(log_err)?;
            log.mcap = Some(l);
        }
        Ok(log)
    }

    /// The context the log's channels are in (every sink of it sees them).
    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// Serves the log's channels live over Foxglove's WebSocket protocol at
    /// `addr` (`name`: the server name Foxglove shows) until
    /// [`ControlLog::finish`]; each cycle's timing tells the clients the
    /// loop's clock. Returns the port listened on (the one chosen for
    /// port 0).
    pub fn serve_live(&mut self, addr: &LiveAddr, name: &str) -> Result<u16, LiveError> {
        let server = LiveServer::start(&self.ctx, addr, name)?;
        let port = server.port();
        if let Some(old) = self.live.replace(server) {
            old.stop();
        }
        Ok(port)
    }

    /// Whether [`ControlLog::finish`] was called (later writes are ignored).
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Number of messages logged so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    fn emit<T: Encode>(
        &mut self,
        pick: impl Fn(&Channels) -> &Channel<T>,
        t: Duration,
        message: &T,
    ) -> Result<(), ControlIoError> {
        if self.finished {
            return Ok(());
        }
        pick(&self.ch).log_with_time(message, ns(t));
        self.messages += 1;
        // A file log: complete records on disk at least every FLUSH_EVERY.
        if let Some(l) = &mut self.mcap
            && self.path.is_some()
            && self
                .last_flush
                .is_none_or(|f| t.saturating_sub(f) >= FLUSH_EVERY)
        {
            l.flush().map_err(log_err)?;
            self.last_flush = Some(t);
        }
        Ok(())
    }

    fn text(
        &mut self,
        t: Duration,
        level: u8,
        name: &str,
        text: &str,
    ) -> Result<(), ControlIoError> {
        let m = text_message(ns(t), level, name, text);
        self.emit(|c| &c.log, t, &m)
    }

    /// A processed frame (`/control/frame`, `/tf`).
    pub fn frame(&mut self, t: Duration, frame: &Frame) -> Result<(), ControlIoError> {
        self.emit(|c| &c.frame, t, frame)?;
        let t_ns = ns(t);
        for o in &frame.fish {
            let tf = planar(
                t_ns,
                format!("fish_{}", o.fish),
                o.pose.x,
                o.pose.y,
                o.pose.heading,
            );
            self.emit(|c| &c.tf, t, &tf)?;
        }
        if let Some(p) = frame.obstacle {
            let tf = planar(t_ns, "obstacle".into(), p.x, p.y, p.heading);
            self.emit(|c| &c.tf, t, &tf)?;
        }
        Ok(())
    }

    /// One cycle's commands and what the radio did with them.
    pub fn commands(
        &mut self,
        t: Duration,
        frame_t_us: u64,
        commands: &[Addressed],
        report: &SendReport,
    ) -> Result<(), ControlIoError> {
        let m = CommandsMessage {
            timestamp: Time::from_ns(ns(t)),
            frame_t_us,
            commands: commands.to_vec(),
            report: *report,
        };
        self.emit(|c| &c.commands, t, &m)
    }

    /// A link event (`/control/link_events` and as text on `/events`).
    pub fn link_event(&mut self, t: Duration, e: &LinkEvent) -> Result<(), ControlIoError> {
        let m = LinkEventMessage {
            timestamp: Time::from_ns(ns(t)),
            event: e.clone(),
        };
        self.emit(|c| &c.link_events, t, &m)?;
        let level = match e {
            LinkEvent::LinkLost { .. }
            | LinkEvent::CommandFailed { .. }
            | LinkEvent::Invalid { .. } => 3,
            LinkEvent::ModeChanged { mode, .. } if *mode == "safe" => 3,
            _ => 1,
        };
        let text = serde_json::to_string(e).unwrap_or_default();
        self.text(t, level, "link", &text)
    }

    /// Every fish's link state.
    pub fn link_states(&mut self, t: Duration, s: &[FishLinkState]) -> Result<(), ControlIoError> {
        let m = LinkStateMessage {
            timestamp: Time::from_ns(ns(t)),
            fish: s.to_vec(),
        };
        self.emit(|c| &c.link_state, t, &m)
    }

    /// A controller event (`/control/events` and as text on `/events`).
    pub fn controller_event(&mut self, t: Duration, e: &Event) -> Result<(), ControlIoError> {
        self.emit(|c| &c.events, t, e)?;
        let name = format!("controller.{}", e.kind);
        let text = match e.fish {
            Some(f) => format!("fish {f}: {}", e.text),
            None => e.text.clone(),
        };
        self.text(t, 2, &name, &text)
    }

    /// An event of the loop itself (pose time-out, stop ...) on `/events`
    /// (level: 1 debug, 2 info, 3 warning, 4 error).
    pub fn loop_event(
        &mut self,
        t: Duration,
        level: u8,
        kind: &str,
        text: &str,
    ) -> Result<(), ControlIoError> {
        self.text(t, level, &format!("loop.{kind}"), text)
    }

    /// One cycle's timing; also tells a live view the loop's clock.
    pub fn timing(&mut self, t: Duration, timing: &CycleTiming) -> Result<(), ControlIoError> {
        if let Some(s) = &self.live
            && !self.finished
        {
            s.broadcast_time(ns(t));
        }
        self.emit(|c| &c.timing, t, timing)
    }

    /// The final report.
    pub fn report(&mut self, t: Duration, report: &LoopReport) -> Result<(), ControlIoError> {
        self.emit(|c| &c.report, t, report)
    }

    /// Writes the summary and footer and flushes: the file is complete and
    /// readable; stops the live view. Later writes are ignored; calling it
    /// again does nothing.
    pub fn finish(&mut self) -> Result<(), ControlIoError> {
        if self.finished {
            return Ok(());
        }
        self.finished = true;
        if let Some(s) = self.live.take() {
            s.stop();
        }
        let Some(l) = self.mcap.take() else {
            return Ok(());
        };
        let mut sink = l.finish().map_err(log_err)?;
        sink.flush()
            .map_err(|e| ControlIoError::Log(format!("flush: {e}")))?;
        if let Sink::File(f) = &sink {
            f.get_ref()
                .sync_all()
                .map_err(|e| ControlIoError::Log(format!("sync: {e}")))?;
        }
        self.closed = Some(sink);
        Ok(())
    }

    /// For a run that failed before it started: stops the live view,
    /// closes the file and removes it, so that no log is left behind.
    pub fn discard(mut self) -> Result<(), ControlIoError> {
        if let Some(s) = self.live.take() {
            s.stop();
        }
        self.finished = true;
        drop(self.mcap.take().map(McapLogger::finish));
        self.closed = None;
        match self.path.take() {
            Some(p) => std::fs::remove_file(&p).map_err(|e| ControlIoError::Open {
                what: "log file",
                path: p.display().to_string(),
                message: format!("cannot remove: {e}"),
            }),
            None => Ok(()),
        }
    }

    /// The bytes of a finished in-memory log (`None` for a file or an
    /// unfinished log).
    pub fn into_bytes(mut self) -> Option<Vec<u8>> {
        match self.closed.take() {
            Some(Sink::Memory(m)) => Some(m.into_inner()),
            _ => None,
        }
    }
}

impl Drop for ControlLog {
    fn drop(&mut self) {
        if let Some(s) = self.live.take() {
            s.stop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poses::PoseStats;
    use crate::radio::{FeedbackState, StopReport};
    use crate::rt::EndReason;
    use crate::stats::StatSummary;
    use crate::types::{Command, Observation, Pose};
    use foxglove::Decode;

    fn ms(k: u64) -> Duration {
        Duration::from_millis(k)
    }

    fn frame(k: u64) -> Frame {
        Frame {
            t_us: k * 40_000,
            fish: vec![Observation {
                fish: 1,
                pose: Pose {
                    x: 0.1 * k as f64,
                    y: 0.5,
                    heading: 0.25,
                },
                speed: 0.2,
            }],
            obstacle: Some(Pose {
                x: 1.0,
                y: 1.0,
                heading: 0.0,
            }),
        }
    }

    fn report() -> LoopReport {
        LoopReport {
            controller_name: "test",
            end: EndReason::Done,
            cycles: 1,
            frames: 1,
            frames_superseded: 0,
            cycles_without_frame: 0,
            overruns: 0,
            missed_cycles: 0,
            pose_timeouts: 0,
            latency: StatSummary::default(),
            jitter: StatSummary::default(),
            cycle_time: StatSummary::default(),
            controller_cost: StatSummary::default(),
            commands: 1,
            controller_events: 1,
            stop: Some(StopReport {
                acknowledged: vec![1],
                ..Default::default()
            }),
            stop_error: None,
            log_error: None,
            poses: PoseStats::default(),
            link: vec![FishLinkState {
                fish: 1,
                mode: Some("swim"),
                feedback: Some(FeedbackState::default()),
                ..Default::default()
            }],
            duration_s: 0.04,
            controller: serde_json::json!({"steps": 1}),
        }
    }

    /// One message on every channel (every link event kind).
    fn every_channel() -> (Vec<u8>, u64) {
        let mut log = ControlLog::in_memory().unwrap();
        let t = ms(40);
        log.frame(t, &frame(1)).unwrap();
        let cmds = [
            Addressed {
                fish: 1,
                command: Command::Gait { nu: 1.0, x: 0.2 },
            },
            Addressed {
                fish: 1,
                command: Command::Stop,
            },
        ];
        let sent = SendReport {
            sent: 1,
            ..Default::default()
        };
        log.commands(t, 40_000, &cmds, &sent).unwrap();
        for e in [
            LinkEvent::LinkUp { fish: 1 },
            LinkEvent::LinkLost { fish: 1 },
            LinkEvent::Acked {
                fish: 1,
                command: "set_gait",
                result: "accepted",
                tries: 1,
            },
            LinkEvent::CommandFailed {
                fish: 1,
                command: "stop",
                tries: 3,
            },
            LinkEvent::PeerRestarted { fish: 1, epoch: 7 },
            LinkEvent::ModeChanged {
                fish: 1,
                mode: "safe",
            },
            LinkEvent::Invalid {
                fish: 1,
                reason: "nu".into(),
            },
        ] {
            log.link_event(t, &e).unwrap();
        }
        log.link_states(t, &report().link).unwrap();
        let ev = Event {
            t_us: 40_000,
            kind: "target".into(),
            fish: Some(1),
            text: "reached".into(),
        };
        log.controller_event(t, &ev).unwrap();
        log.loop_event(t, 3, "pose_timeout", "no frame").unwrap();
        log.timing(t, &CycleTiming::default()).unwrap();
        log.report(t, &report()).unwrap();
        let n = log.message_count();
        log.finish().unwrap();
        // Ignored once finished.
        log.timing(ms(80), &CycleTiming::default()).unwrap();
        assert_eq!(log.message_count(), n);
        (log.into_bytes().unwrap(), n)
    }

    /// Every JSON channel's schema, as the SDK writes it in the Schema
    /// record, parses as JSON, is an object with properties and has no
    /// `$ref`; `/tf` and `/events` are Foxglove's protobuf messages; the
    /// same calls give the same bytes.
    #[test]
    fn every_channel_has_a_derived_schema_foxglove_reads() {
        let (bytes, n) = every_channel();
        assert_eq!(every_channel().0, bytes);
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        let mut json = Vec::new();
        for s in summary.schemas.values() {
            match s.encoding.as_str() {
                "jsonschema" => {
                    let v: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
                    assert_eq!(v["type"], "object", "{}: {v}", s.name);
                    assert!(v["properties"].is_object(), "{}: {v}", s.name);
                    assert!(v["properties"]["timestamp"].is_object() || !s.name.contains("Link"));
                    assert!(
                        !String::from_utf8_lossy(&s.data).contains("$ref"),
                        "{}",
                        s.name
                    );
                    json.push(s.name.clone());
                }
                "protobuf" => assert!(s.name.starts_with("foxglove."), "{}", s.name),
                e => panic!("{}: schema encoding {e}", s.name),
            }
        }
        json.sort();
        assert_eq!(
            json,
            [
                "shoal.control.Commands",
                "shoal.control.CycleTiming",
                "shoal.control.Event",
                "shoal.control.Frame",
                "shoal.control.LinkEvent",
                "shoal.control.LinkState",
                "shoal.control.LoopReport",
            ]
        );
        let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(|m| m.unwrap())
            .collect();
        assert_eq!(msgs.len() as u64, n);
        for m in &msgs {
            match m.channel.topic.as_str() {
                TF_TOPIC => {
                    let tf = FrameTransform::decode(&m.data[..]).unwrap();
                    assert_eq!(tf.parent_frame_id, "tank");
                }
                LOG_TOPIC => {
                    Log::decode(&m.data[..]).unwrap();
                }
                FRAME_TOPIC => {
                    let f: Frame = serde_json::from_slice(&m.data).unwrap();
                    assert_eq!(f, frame(1));
                }
                _ => {
                    let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
                    assert!(v.is_object());
                }
            }
        }
        let tf: Vec<_> = msgs
            .iter()
            .filter(|m| m.channel.topic == TF_TOPIC)
            .collect();
        assert_eq!(tf.len(), 2); // the fish and the obstacle
        let ev: Vec<_> = msgs
            .iter()
            .filter(|m| m.channel.topic == LINK_EVENTS_TOPIC)
            .map(|m| serde_json::from_slice::<serde_json::Value>(&m.data).unwrap())
            .collect();
        assert_eq!(ev[0]["event"], "link_up");
        assert_eq!(ev[0]["timestamp"]["nsec"], 40_000_000);
        let warn = msgs
            .iter()
            .filter(|m| m.channel.topic == LOG_TOPIC)
            .map(|m| Log::decode(&m.data[..]).unwrap())
            .find(|l| l.name == "loop.pose_timeout")
            .unwrap();
        assert_eq!(warn.level, foxglove::messages::log::Level::Warning as i32);
    }

    /// A file log is on disk, in complete records, up to half a second of
    /// loop time before its newest message, without being finished.
    #[test]
    fn a_file_log_is_flushed_every_half_second_of_loop_time() {
        let dir = std::env::temp_dir().join(format!("shoal-control-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("flush.mcap");
        let mut log = ControlLog::create(&path).unwrap();
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        for k in 0..100u64 {
            let t = ms(40 * k);
            let timing = CycleTiming {
                cycle: k,
                ..Default::default()
            };
            log.timing(t, &timing).unwrap();
            let bytes = std::fs::read(&path).unwrap();
            let got: Vec<u64> = mcap::MessageStream::new_with_options(&bytes, opts)
                .unwrap()
                .map_while(Result::ok)
                .map(|m| m.log_time)
                .collect();
            let on_disk = got.len() as u64;
            // Every cycle at least 0.5 s older than this one is on disk.
            let due = (40 * k).saturating_sub(500) / 40 + 1;
            assert!(on_disk >= due.min(k + 1), "cycle {k}: {on_disk} on disk");
            assert!(
                got.iter()
                    .enumerate()
                    .all(|(i, &t)| t == 40_000_000 * i as u64)
            );
        }
        log.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 100);
        // A log discarded before the run leaves no file.
        let gone = dir.join("gone.mcap");
        let log = ControlLog::create(&gone).unwrap();
        assert!(gone.exists());
        log.discard().unwrap();
        assert!(!gone.exists());
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Without a file the channels exist, a live view serves them and
    /// `finish` stops it (and returns).
    #[test]
    fn a_log_without_a_file_takes_every_message() {
        let mut log = ControlLog::without_file();
        let addr: LiveAddr = "127.0.0.1:0".parse().unwrap();
        let port = log.serve_live(&addr, "test").unwrap();
        assert!(port > 0);
        std::net::TcpStream::connect(("127.0.0.1", port)).unwrap();
        log.frame(ms(0), &frame(0)).unwrap();
        log.timing(ms(0), &CycleTiming::default()).unwrap();
        assert_eq!(log.message_count(), 4); // frame, two transforms, timing
        assert!(log.context().get_channel_by_topic(FRAME_TOPIC).is_some());
        log.finish().unwrap();
        assert!(log.is_finished());
        assert!(log.into_bytes().is_none());
    }
}
