//! Where the camera's poses come from: a [`PoseSource`] trait, a UDP pose
//! feed ([`UdpPoses`], one JSON datagram per camera frame with every fish,
//! format in `docs/control.md`) and replay of a recorded MCAP log
//! ([`McapReplay`]).
//!
//! Every source hands the loop only validated frames: finite poses, fish
//! addresses in 1..=254 (each at most once), capture times strictly
//! increasing. Anything else is counted by reason in [`PoseStats`] and
//! skipped; no input makes a source panic.

use std::collections::{BTreeMap, VecDeque};
use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::time::{Duration, Instant};

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::rt::{Clock, ControlIoError, RealClock};
use crate::types::{Frame, Observation, Pose};

/// A source of camera frames.
///
/// Sources in real time block in [`PoseSource::next`] for at most `timeout`
/// of wall-clock time; sources in simulated time (a replay or a simulator
/// sharing a [`crate::rt::ManualClock`] with the loop) advance that clock
/// instead of sleeping. Frames come out in capture order.
pub trait PoseSource: Send {
    /// The next valid frame, waiting at most `timeout` (zero: only what has
    /// already arrived). `Ok(None)` when nothing valid arrived in time;
    /// invalid input is counted in [`PoseSource::stats`], never returned as
    /// an error. Errors are failures of the source itself (a closed socket).
    fn next(&mut self, timeout: Duration) -> Result<Option<Frame>, ControlIoError>;

    /// What the source received, accepted and rejected so far.
    fn stats(&self) -> PoseStats;

    /// Whether the source has no more frames, ever (the end of a replay).
    /// A live feed is never finished: a silent camera is a pose time-out.
    fn is_finished(&self) -> bool {
        false
    }
}

impl<P: PoseSource + ?Sized> PoseSource for Box<P> {
    fn next(&mut self, timeout: Duration) -> Result<Option<Frame>, ControlIoError> {
        (**self).next(timeout)
    }
    fn stats(&self) -> PoseStats {
        (**self).stats()
    }
    fn is_finished(&self) -> bool {
        (**self).is_finished()
    }
}

/// Why a datagram (or a recorded message) was not turned into a frame.
#[derive(Debug, Clone, PartialEq, thiserror::Error, Serialize, JsonSchema)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum PoseReject {
    /// Not UTF-8 JSON, or not a JSON object.
    #[error("not a JSON object: {message}")]
    NotJson {
        /// The parser's message.
        message: String,
    },
    /// A NaN or infinite number (`NaN`, `Infinity` are not JSON, but
    /// Python's `json.dumps` writes them unless `allow_nan=False`).
    #[error("{field} is not a finite number")]
    NotFinite {
        /// The field, e.g. `fish[2].x`, or `a number` when the parser could
        /// not say which.
        field: String,
    },
    /// A required field is missing.
    #[error("missing field {field}")]
    MissingField {
        /// The field.
        field: String,
    },
    /// A field has the wrong JSON type.
    #[error("{field} must be {expected}")]
    WrongType {
        /// The field.
        field: String,
        /// What it must be.
        expected: &'static str,
    },
    /// A field the format does not define (a misspelt field is never
    /// silently ignored).
    #[error("unknown field {field}")]
    UnknownField {
        /// The field.
        field: String,
    },
    /// The format version `v` is not 1.
    #[error("unsupported format version {v} (this reader knows version 1)")]
    Version {
        /// The version given.
        v: i64,
    },
    /// A fish id outside the link addresses 1..=254, or not an integer.
    #[error("{field} = {value} is not a fish address (1..=254)")]
    BadId {
        /// The field.
        field: String,
        /// The value as written.
        value: String,
    },
    /// A fish id that is not one of the scenario's fish.
    #[error("fish {id} is not one of the expected fish")]
    UnknownFish {
        /// The id.
        id: u8,
    },
    /// The same fish twice in one frame.
    #[error("fish {id} appears twice")]
    DuplicateId {
        /// The id.
        id: u8,
    },
    /// A finite value outside its range (a negative speed, a position
    /// further than `max_abs_position` from the origin).
    #[error("{field} = {value} is out of range")]
    OutOfRange {
        /// The field.
        field: String,
        /// The value.
        value: f64,
    },
    /// More fish than there are addresses.
    #[error("{count} fish in one frame (at most 254)")]
    TooManyFish {
        /// The count.
        count: usize,
    },
    /// A capture time not later than the newest frame accepted (a late or
    /// repeated datagram).
    #[error("t_us {t_us} is not after the newest frame's {newest_us}")]
    Stale {
        /// The datagram's capture time.
        t_us: u64,
        /// The newest accepted capture time.
        newest_us: u64,
    },
}

impl PoseReject {
    /// The reason's snake-case name (the key in [`PoseStats::rejected`]).
    pub fn kind(&self) -> &'static str {
        match self {
            PoseReject::NotJson { .. } => "not_json",
            PoseReject::NotFinite { .. } => "not_finite",
            PoseReject::MissingField { .. } => "missing_field",
            PoseReject::WrongType { .. } => "wrong_type",
            PoseReject::UnknownField { .. } => "unknown_field",
            PoseReject::Version { .. } => "version",
            PoseReject::BadId { .. } => "bad_id",
            PoseReject::UnknownFish { .. } => "unknown_fish",
            PoseReject::DuplicateId { .. } => "duplicate_id",
            PoseReject::OutOfRange { .. } => "out_of_range",
            PoseReject::TooManyFish { .. } => "too_many_fish",
            PoseReject::Stale { .. } => "stale",
        }
    }
}

/// Counters of a pose source.
#[derive(Debug, Clone, PartialEq, Default, Serialize, JsonSchema)]
pub struct PoseStats {
    /// Datagrams (or recorded messages) received.
    pub received: u64,
    /// Frames accepted and handed out.
    pub accepted: u64,
    /// Rejected inputs by reason ([`PoseReject::kind`]); stale datagrams are
    /// under `"stale"`.
    pub rejected: BTreeMap<&'static str, u64>,
    /// Times the source accepted a capture clock that went backwards after
    /// [`PoseFeedConfig::resync_after`] stale datagrams in a row (a
    /// restarted tracker).
    pub resyncs: u64,
    /// The last rejection, for display.
    pub last_reject: Option<PoseReject>,
}

impl PoseStats {
    /// Rejections of one kind.
    pub fn rejected(&self, kind: &str) -> u64 {
        self.rejected.get(kind).copied().unwrap_or(0)
    }

    /// All rejections.
    pub fn rejected_total(&self) -> u64 {
        self.rejected.values().sum()
    }

    fn reject(&mut self, r: PoseReject) {
        *self.rejected.entry(r.kind()).or_insert(0) += 1;
        self.last_reject = Some(r);
    }
}

/// Validation settings of a pose feed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PoseFeedConfig {
    /// The fish the scenario expects; a frame naming another fish is
    /// rejected ([`PoseReject::UnknownFish`]). `None` accepts 1..=254.
    pub fish: Option<Vec<u8>>,
    /// Largest |x| and |y| accepted (m); the default, 1000 m, only keeps
    /// absurd values out.
    pub max_abs_position: f64,
    /// After this many stale datagrams in a row the feed accepts the new,
    /// earlier capture clock (the tracker restarted) and counts a resync;
    /// 0 never does. Default 25 (one second of a 25 Hz camera).
    pub resync_after: u32,
}

impl Default for PoseFeedConfig {
    fn default() -> Self {
        PoseFeedConfig {
            fish: None,
            max_abs_position: 1000.0,
            resync_after: 25,
        }
    }
}

impl PoseFeedConfig {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), ControlIoError> {
        if !(self.max_abs_position.is_finite() && self.max_abs_position > 0.0) {
            return Err(ControlIoError::config(
                "max_abs_position",
                format!("must be finite and > 0, not {}", self.max_abs_position),
            ));
        }
        if let Some(f) = &self.fish
            && let Some(bad) = f.iter().find(|&&a| a == 0 || a == 255)
        {
            return Err(ControlIoError::config(
                "fish",
                format!("{bad} is not a fish address (1..=254)"),
            ));
        }
        Ok(())
    }
}

/// Wraps an angle into (-pi, pi] (shoal-math's one angle wrap, the same as
/// [`crate::steer::wrap_pi`]).
pub use shoal_math::wrap_pi as wrap_angle;

fn number(obj: &Map<String, Value>, key: &str, path: &str) -> Result<Option<f64>, PoseReject> {
    match obj.get(key) {
        None | Some(Value::Null) => Ok(None),
        Some(Value::Number(n)) => match n.as_f64() {
            Some(v) if v.is_finite() => Ok(Some(v)),
            _ => Err(PoseReject::NotFinite {
                field: format!("{path}{key}"),
            }),
        },
        Some(_) => Err(PoseReject::WrongType {
            field: format!("{path}{key}"),
            expected: "a number",
        }),
    }
}

fn required(obj: &Map<String, Value>, key: &str, path: &str) -> Result<f64, PoseReject> {
    number(obj, key, path)?.ok_or_else(|| PoseReject::MissingField {
        field: format!("{path}{key}"),
    })
}

fn only_fields(obj: &Map<String, Value>, allowed: &[&str], path: &str) -> Result<(), PoseReject> {
    match obj.keys().find(|k| !allowed.contains(&k.as_str())) {
        Some(k) => Err(PoseReject::UnknownField {
            field: format!("{path}{k}"),
        }),
        None => Ok(()),
    }
}

fn position(v: f64, field: String, cfg: &PoseFeedConfig) -> Result<f64, PoseReject> {
    if v.abs() > cfg.max_abs_position {
        Err(PoseReject::OutOfRange { field, value: v })
    } else {
        Ok(v)
    }
}

fn pose(obj: &Map<String, Value>, path: &str, cfg: &PoseFeedConfig) -> Result<Pose, PoseReject> {
    Ok(Pose {
        x: position(required(obj, "x", path)?, format!("{path}x"), cfg)?,
        y: position(required(obj, "y", path)?, format!("{path}y"), cfg)?,
        heading: wrap_angle(required(obj, "heading", path)?),
    })
}

/// Parses and validates one pose datagram (the format of `docs/control.md`)
/// without the time-order check. A fish without `speed` gets speed 0 here;
/// [`UdpPoses`] estimates it from the previous frame instead.
///
/// Returns the frame and, per fish, whether its speed was given.
pub fn parse_datagram(bytes: &[u8], cfg: &PoseFeedConfig) -> Result<Frame, PoseReject> {
    parse_with_speed_flags(bytes, cfg).map(|(f, _)| f)
}

fn parse_with_speed_flags(
    bytes: &[u8],
    cfg: &PoseFeedConfig,
) -> Result<(Frame, Vec<bool>), PoseReject> {
    let text = std::str::from_utf8(bytes).map_err(|e| PoseReject::NotJson {
        message: format!("not UTF-8: {e}"),
    })?;
    let value: Value = serde_json::from_str(text).map_err(|e| {
        if text.contains("NaN") || text.contains("Infinity") {
            PoseReject::NotFinite {
                field: "a number".into(),
            }
        } else {
            PoseReject::NotJson {
                message: e.to_string(),
            }
        }
    })?;
    let Value::Object(top) = value else {
        return Err(PoseReject::NotJson {
            message: "the datagram is not a JSON object".into(),
        });
    };
    only_fields(&top, &["v", "t_us", "fish", "obstacle"], "")?;
    if let Some(v) = top.get("v") {
        match v.as_i64() {
            Some(1) => {}
            Some(v) => return Err(PoseReject::Version { v }),
            None => {
                return Err(PoseReject::WrongType {
                    field: "v".into(),
                    expected: "the integer 1",
                });
            }
        }
    }
    let t_us = match top.get("t_us") {
        None => {
            return Err(PoseReject::MissingField {
                field: "t_us".into(),
            });
        }
        Some(v) => v.as_u64().ok_or(PoseReject::WrongType {
            field: "t_us".into(),
            expected: "a non-negative integer (µs)",
        })?,
    };
    let list = match top.get("fish") {
        None => {
            return Err(PoseReject::MissingField {
                field: "fish".into(),
            });
        }
        Some(Value::Array(a)) => a,
        Some(_) => {
            return Err(PoseReject::WrongType {
                field: "fish".into(),
                expected: "an array",
            });
        }
    };
    if list.len() > 254 {
        return Err(PoseReject::TooManyFish { count: list.len() });
    }
    let mut fish = Vec::with_capacity(list.len());
    let mut given = Vec::with_capacity(list.len());
    for (k, item) in list.iter().enumerate() {
        let path = format!("fish[{k}].");
        let Value::Object(o) = item else {
            return Err(PoseReject::WrongType {
                field: format!("fish[{k}]"),
                expected: "an object",
            });
        };
        only_fields(o, &["id", "x", "y", "heading", "speed"], &path)?;
        let id = match o.get("id") {
            None => {
                return Err(PoseReject::MissingField {
                    field: format!("{path}id"),
                });
            }
            Some(v) => match v.as_u64() {
                Some(a @ 1..=254) => a as u8,
                _ => {
                    return Err(PoseReject::BadId {
                        field: format!("{path}id"),
                        value: v.to_string(),
                    });
                }
            },
        };
        if let Some(allowed) = &cfg.fish
            && !allowed.contains(&id)
        {
            return Err(PoseReject::UnknownFish { id });
        }
        if fish.iter().any(|o: &Observation| o.fish == id) {
            return Err(PoseReject::DuplicateId { id });
        }
        let p = pose(o, &path, cfg)?;
        let speed = number(o, "speed", &path)?;
        if let Some(s) = speed
            && s < 0.0
        {
            return Err(PoseReject::OutOfRange {
                field: format!("{path}speed"),
                value: s,
            });
        }
        given.push(speed.is_some());
        fish.push(Observation {
            fish: id,
            pose: p,
            speed: speed.unwrap_or(0.0),
        });
    }
    let obstacle = match top.get("obstacle") {
        None | Some(Value::Null) => None,
        Some(Value::Object(o)) => {
            only_fields(o, &["x", "y", "heading"], "obstacle.")?;
            Some(pose(o, "obstacle.", cfg)?)
        }
        Some(_) => {
            return Err(PoseReject::WrongType {
                field: "obstacle".into(),
                expected: "an object or null",
            });
        }
    };
    Ok((
        Frame {
            t_us,
            fish,
            obstacle,
        },
        given,
    ))
}

/// One fish of an encoded datagram (field order as in `docs/control.md`).
#[derive(Serialize)]
struct WireFish {
    id: u8,
    x: f64,
    y: f64,
    heading: f64,
    speed: f64,
}

/// A pose of an encoded datagram (the obstacle's).
#[derive(Serialize)]
struct WirePose {
    x: f64,
    y: f64,
    heading: f64,
}

/// An encoded datagram.
#[derive(Serialize)]
struct WireFrame {
    v: u8,
    t_us: u64,
    fish: Vec<WireFish>,
    obstacle: Option<WirePose>,
}

fn finite_field(field: String, v: f64) -> Result<f64, PoseReject> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(PoseReject::NotFinite { field })
    }
}

/// Encodes one camera frame as a pose datagram of format version 1 (the
/// format of `docs/control.md`, "The pose datagram"), the inverse of
/// [`parse_datagram`]: `{"v":1,"t_us":...,"fish":[{"id","x","y","heading",
/// "speed"}],"obstacle":{...} | null}`. Numbers are written in the shortest
/// form that reads back to the same `f64` (serde_json), so
/// `parse_datagram(&encode_datagram(f)?, cfg)` gives `f` back exactly when
/// its headings are already in (-pi, pi] (the reader wraps them) and its
/// positions within the reader's `max_abs_position`. A frame the reader
/// would reject whatever its configuration is an error with the reader's
/// reason and field: a NaN or infinite value (`not_finite`), an address
/// outside 1..=254 (`bad_id`), a fish listed twice (`duplicate_id`), a
/// negative speed (`out_of_range`), more than 254 fish (`too_many_fish`).
/// Positions are written as given; a sender that wants small datagrams
/// rounds them first (`python/examples/pose_sender.py` sends 10 µm).
pub fn encode_datagram(frame: &Frame) -> Result<Vec<u8>, PoseReject> {
    if frame.fish.len() > 254 {
        return Err(PoseReject::TooManyFish {
            count: frame.fish.len(),
        });
    }
    let mut fish = Vec::with_capacity(frame.fish.len());
    for (k, o) in frame.fish.iter().enumerate() {
        if o.fish == 0 || o.fish == 255 {
            return Err(PoseReject::BadId {
                field: format!("fish[{k}].id"),
                value: o.fish.to_string(),
            });
        }
        if frame.fish[..k].iter().any(|p| p.fish == o.fish) {
            return Err(PoseReject::DuplicateId { id: o.fish });
        }
        let speed = finite_field(format!("fish[{k}].speed"), o.speed)?;
        if speed < 0.0 {
            return Err(PoseReject::OutOfRange {
                field: format!("fish[{k}].speed"),
                value: speed,
            });
        }
        fish.push(WireFish {
            id: o.fish,
            x: finite_field(format!("fish[{k}].x"), o.pose.x)?,
            y: finite_field(format!("fish[{k}].y"), o.pose.y)?,
            heading: finite_field(format!("fish[{k}].heading"), o.pose.heading)?,
            speed,
        });
    }
    let obstacle = match frame.obstacle {
        None => None,
        Some(p) => Some(WirePose {
            x: finite_field("obstacle.x".into(), p.x)?,
            y: finite_field("obstacle.y".into(), p.y)?,
            heading: finite_field("obstacle.heading".into(), p.heading)?,
        }),
    };
    let wire = WireFrame {
        v: 1,
        t_us: frame.t_us,
        fish,
        obstacle,
    };
    // Serializing plain numbers and strings into memory cannot fail; the
    // error is mapped anyway rather than unwrapped.
    serde_json::to_vec(&wire).map_err(|e| PoseReject::NotJson {
        message: e.to_string(),
    })
}

/// The time-order rule shared by the sources: a frame must be newer than
/// the newest accepted one; after `resync_after` stale ones in a row the
/// source follows the new clock.
#[derive(Debug, Clone, Default)]
struct Order {
    newest_us: Option<u64>,
    stale_run: u32,
}

impl Order {
    fn admit(&mut self, t_us: u64, resync_after: u32, stats: &mut PoseStats) -> bool {
        match self.newest_us {
            Some(n) if t_us <= n => {
                self.stale_run += 1;
                if resync_after > 0 && self.stale_run >= resync_after {
                    stats.resyncs += 1;
                    self.stale_run = 0;
                    self.newest_us = Some(t_us);
                    return true;
                }
                stats.reject(PoseReject::Stale { t_us, newest_us: n });
                false
            }
            _ => {
                self.stale_run = 0;
                self.newest_us = Some(t_us);
                true
            }
        }
    }
}

/// Largest UDP payload (IPv4: 65 507 bytes); the receive buffer holds it.
const MAX_DATAGRAM: usize = 65_536;

/// The UDP pose feed: one JSON datagram per camera frame with every fish
/// (`docs/control.md`, "The pose datagram"), received on a bound local
/// address from any sender.
pub struct UdpPoses {
    socket: UdpSocket,
    cfg: PoseFeedConfig,
    order: Order,
    stats: PoseStats,
    buf: Vec<u8>,
    /// Per fish: capture time (µs) and position of the last accepted
    /// observation, for speeds the tracker did not send.
    previous: BTreeMap<u8, (u64, f64, f64)>,
    nonblocking: bool,
}

impl UdpPoses {
    /// Binds `addr` (`"127.0.0.1:9870"`, `"0.0.0.0:9870"`, with or without a
    /// `udp://` prefix; port 0 picks a free port, see
    /// [`UdpPoses::local_addr`]).
    pub fn bind(addr: &str, cfg: PoseFeedConfig) -> Result<Self, ControlIoError> {
        cfg.validate()?;
        let plain = addr.strip_prefix("udp://").unwrap_or(addr);
        let socket = UdpSocket::bind(plain).map_err(|source| ControlIoError::Bind {
            addr: addr.to_string(),
            source,
        })?;
        Ok(UdpPoses {
            socket,
            cfg,
            order: Order::default(),
            stats: PoseStats::default(),
            buf: vec![0; MAX_DATAGRAM],
            previous: BTreeMap::new(),
            nonblocking: false,
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> Result<SocketAddr, ControlIoError> {
        self.socket
            .local_addr()
            .map_err(|source| ControlIoError::Io {
                what: "pose feed socket",
                source,
            })
    }

    /// Validates one datagram as if it had been received (counts it).
    fn accept(&mut self, n: usize) -> Option<Frame> {
        self.stats.received += 1;
        let bytes = self.buf.get(..n).unwrap_or(&[]);
        let (mut frame, given) = match parse_with_speed_flags(bytes, &self.cfg) {
            Ok(x) => x,
            Err(r) => {
                self.stats.reject(r);
                return None;
            }
        };
        if !self
            .order
            .admit(frame.t_us, self.cfg.resync_after, &mut self.stats)
        {
            return None;
        }
        for (o, given) in frame.fish.iter_mut().zip(given) {
            let prev = self
                .previous
                .insert(o.fish, (frame.t_us, o.pose.x, o.pose.y));
            if !given {
                o.speed = match prev {
                    Some((t, x, y)) if frame.t_us > t && frame.t_us - t <= 1_000_000 => {
                        let dt = (frame.t_us - t) as f64 * 1e-6;
                        (o.pose.x - x).hypot(o.pose.y - y) / dt
                    }
                    _ => 0.0,
                };
            }
        }
        self.stats.accepted += 1;
        Some(frame)
    }

    fn set_wait(&mut self, left: Duration) -> Result<(), ControlIoError> {
        let io = |source| ControlIoError::Io {
            what: "pose feed socket",
            source,
        };
        if left.is_zero() {
            if !self.nonblocking {
                self.socket.set_nonblocking(true).map_err(io)?;
                self.nonblocking = true;
            }
        } else {
            if self.nonblocking {
                self.socket.set_nonblocking(false).map_err(io)?;
                self.nonblocking = false;
            }
            self.socket.set_read_timeout(Some(left)).map_err(io)?;
        }
        Ok(())
    }
}

/// The last part of a wait that [`UdpPoses::next`] polls instead of
/// blocking on the socket's read time-out (longer than a kernel tick).
const COARSE_WAIT: Duration = Duration::from_millis(5);
/// Sleep between two polls in that last part.
const POLL_STEP: Duration = Duration::from_micros(200);

impl PoseSource for UdpPoses {
    fn next(&mut self, timeout: Duration) -> Result<Option<Frame>, ControlIoError> {
        let deadline = crate::rt::deadline_after(timeout);
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            // A socket read time-out (SO_RCVTIMEO) ends on a kernel tick
            // (4 ms at HZ = 250), which made every cycle start ~4 ms late:
            // block only until COARSE_WAIT before the deadline, then poll
            // with short precise sleeps.
            let block = left.saturating_sub(COARSE_WAIT);
            self.set_wait(block)?;
            match self.socket.recv(&mut self.buf) {
                Ok(n) => {
                    if let Some(f) = self.accept(n) {
                        return Ok(Some(f));
                    }
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    let rest = deadline.saturating_duration_since(Instant::now());
                    if rest.is_zero() {
                        return Ok(None);
                    }
                    if block.is_zero() {
                        std::thread::sleep(rest.min(POLL_STEP));
                    }
                }
                // ICMP port-unreachable from an earlier send, a signal: retry.
                Err(e)
                    if matches!(
                        e.kind(),
                        ErrorKind::Interrupted
                            | ErrorKind::ConnectionRefused
                            | ErrorKind::ConnectionReset
                    ) =>
                {
                    if Instant::now() >= deadline {
                        return Ok(None);
                    }
                }
                Err(source) => {
                    return Err(ControlIoError::Io {
                        what: "pose feed socket",
                        source,
                    });
                }
            }
        }
    }

    fn stats(&self) -> PoseStats {
        self.stats.clone()
    }
}

/// How a replay paces its frames.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "mode", rename_all = "snake_case")]
pub enum ReplaySpeed {
    /// At the recorded capture times divided by `factor` (1 = as recorded,
    /// 2 = twice as fast), on the replay's clock. With a
    /// [`crate::rt::ManualClock`] shared with the loop this runs as fast as
    /// the computer can while every cycle still sees the recorded timing.
    Recorded {
        /// Speed-up factor, > 0.
        factor: f64,
    },
    /// Every frame is available at once (for tools that pull frames
    /// without a loop).
    Unpaced,
}

/// Replays camera frames from an MCAP log: the loop's own
/// `/control/frame` channel ([`crate::log::FRAME_TOPIC`]) if the file has
/// it, otherwise the simulator's `/fish_i/camera` channels (fish index i is
/// link address i + 1, observations of one capture time form one frame)
/// with the obstacle from `/obstacle` (the newest pose at or before the
/// capture time).
///
/// The file is read once at construction; only the frames are kept.
/// Chunks must be uncompressed (as every shoal log is). A file cut off by a
/// crash replays up to its last complete chunk (counted as
/// `"truncated_file"` in [`PoseStats::rejected`]); a file without frames is
/// an error.
pub struct McapReplay<K: Clock = RealClock> {
    frames: VecDeque<Frame>,
    total: usize,
    speed: ReplaySpeed,
    clock: K,
    /// (clock time, capture time) of the first frame handed out.
    origin: Option<(Duration, u64)>,
    stats: PoseStats,
}

impl McapReplay<RealClock> {
    /// Opens `path` and replays it in real time at `speed`.
    pub fn open(path: impl AsRef<Path>, speed: ReplaySpeed) -> Result<Self, ControlIoError> {
        McapReplay::open_with_clock(path, speed, RealClock::new())
    }
}

impl<K: Clock> McapReplay<K> {
    /// Opens `path` and replays it on `clock`.
    pub fn open_with_clock(
        path: impl AsRef<Path>,
        speed: ReplaySpeed,
        clock: K,
    ) -> Result<Self, ControlIoError> {
        let p = path.as_ref();
        let bytes = std::fs::read(p).map_err(|e| ControlIoError::Replay {
            path: p.display().to_string(),
            message: e.to_string(),
        })?;
        Self::from_bytes(&bytes, speed, clock).map_err(|e| match e {
            ControlIoError::Replay { message, .. } => ControlIoError::Replay {
                path: p.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Replays an MCAP file held in memory.
    pub fn from_bytes(bytes: &[u8], speed: ReplaySpeed, clock: K) -> Result<Self, ControlIoError> {
        if let ReplaySpeed::Recorded { factor } = speed
            && !(factor.is_finite() && factor > 0.0)
        {
            return Err(ControlIoError::config(
                "replay speed",
                format!("factor must be finite and > 0, not {factor}"),
            ));
        }
        let mut stats = PoseStats::default();
        let frames = read_frames(bytes, &mut stats)?;
        Ok(McapReplay {
            total: frames.len(),
            frames: frames.into(),
            speed,
            clock,
            origin: None,
            stats,
        })
    }

    /// Frames in the file (after validation).
    pub fn len(&self) -> usize {
        self.total
    }

    /// Whether the file held no valid frame.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// Frames not handed out yet.
    pub fn remaining(&self) -> usize {
        self.frames.len()
    }

    fn due(&mut self, t_us: u64) -> Duration {
        let (c0, t0) = *self.origin.get_or_insert((self.clock.now(), t_us));
        match self.speed {
            ReplaySpeed::Unpaced => Duration::ZERO,
            ReplaySpeed::Recorded { factor } => {
                let after = t_us.saturating_sub(t0) as f64 * 1e-6 / factor;
                c0.saturating_add(Duration::try_from_secs_f64(after).unwrap_or(Duration::MAX))
            }
        }
    }
}

impl<K: Clock> PoseSource for McapReplay<K> {
    fn next(&mut self, timeout: Duration) -> Result<Option<Frame>, ControlIoError> {
        let Some(t_us) = self.frames.front().map(|f| f.t_us) else {
            return Ok(None);
        };
        let due = self.due(t_us);
        let now = self.clock.now();
        if due > now {
            if due > now + timeout {
                self.clock.sleep_until(now + timeout);
                return Ok(None);
            }
            self.clock.sleep_until(due);
        }
        let f = self.frames.pop_front();
        if f.is_some() {
            self.stats.accepted += 1;
        }
        Ok(f)
    }

    fn stats(&self) -> PoseStats {
        self.stats.clone()
    }

    fn is_finished(&self) -> bool {
        self.frames.is_empty()
    }
}

/// The topic prefix and suffix of the simulator's camera channels.
const SIM_CAMERA: (&str, &str) = ("/fish_", "/camera");
/// The simulator's obstacle channel (foxglove.PosesInFrame).
const SIM_OBSTACLE: &str = "/obstacle";

/// The obstacle's pose from a simulator log's `/obstacle` message
/// (`foxglove.PosesInFrame`: protobuf since the logs are written with the
/// Foxglove SDK, JSON in older logs); `None` for a message without a
/// finite pose.
fn sim_obstacle_pose(encoding: &str, data: &[u8]) -> Option<Pose> {
    let yaw = |qx: f64, qy: f64, qz: f64, qw: f64| {
        (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz))
    };
    let pose = if encoding == "protobuf" {
        use foxglove::Decode;
        let m = foxglove::messages::PosesInFrame::decode(data).ok()?;
        let p = m.poses.first()?;
        let (pos, q) = (p.position.as_ref()?, p.orientation.as_ref()?);
        Pose {
            x: pos.x,
            y: pos.y,
            heading: yaw(q.x, q.y, q.z, q.w),
        }
    } else {
        let v = serde_json::from_slice::<Value>(data).ok()?;
        let p = v.get("poses").and_then(|p| p.get(0))?;
        let x = obj_f64(p, &["position", "x"])?;
        let y = obj_f64(p, &["position", "y"])?;
        let q = |k| obj_f64(p, &["orientation", k]).unwrap_or(0.0);
        Pose {
            x,
            y,
            heading: yaw(q("x"), q("y"), q("z"), q("w")),
        }
    };
    (pose.x.is_finite() && pose.y.is_finite() && pose.heading.is_finite()).then_some(pose)
}

fn sim_fish_index(topic: &str) -> Option<usize> {
    topic
        .strip_prefix(SIM_CAMERA.0)?
        .strip_suffix(SIM_CAMERA.1)?
        .parse()
        .ok()
}

fn obj_f64(v: &Value, path: &[&str]) -> Option<f64> {
    let mut cur = v;
    for k in path {
        cur = cur.get(k)?;
    }
    cur.as_f64()
}

fn read_frames(bytes: &[u8], stats: &mut PoseStats) -> Result<Vec<Frame>, ControlIoError> {
    let replay_err = |message: String| ControlIoError::Replay {
        path: "<memory>".into(),
        message,
    };
    let stream = mcap::MessageStream::new(bytes).map_err(|e| replay_err(e.to_string()))?;
    let cfg = PoseFeedConfig::default();
    let mut control: Vec<Frame> = Vec::new();
    // (t_ns, fish address, observation) from the simulator's channels.
    let mut camera: BTreeMap<u64, Vec<Observation>> = BTreeMap::new();
    let mut obstacle: Vec<(u64, Pose)> = Vec::new();
    let mut tail_error = None;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) => {
                // A log cut off by a crash: keep what came before.
                tail_error = Some(e.to_string());
                break;
            }
        };
        let topic = m.channel.topic.as_str();
        if topic == crate::log::FRAME_TOPIC {
            stats.received += 1;
            match serde_json::from_slice::<Frame>(&m.data) {
                Ok(f) => match check_frame(f, &cfg) {
                    Ok(f) => control.push(f),
                    Err(r) => stats.reject(r),
                },
                Err(e) => stats.reject(PoseReject::NotJson {
                    message: e.to_string(),
                }),
            }
        } else if let Some(i) = sim_fish_index(topic) {
            stats.received += 1;
            let v: Value = match serde_json::from_slice(&m.data) {
                Ok(v) => v,
                Err(e) => {
                    stats.reject(PoseReject::NotJson {
                        message: e.to_string(),
                    });
                    continue;
                }
            };
            let Some(addr) = u8::try_from(i + 1).ok().filter(|a| *a <= 254) else {
                stats.reject(PoseReject::BadId {
                    field: "topic".into(),
                    value: topic.to_string(),
                });
                continue;
            };
            let (Some(x), Some(y), Some(h)) = (
                obj_f64(&v, &["x"]),
                obj_f64(&v, &["y"]),
                obj_f64(&v, &["heading"]),
            ) else {
                stats.reject(PoseReject::MissingField {
                    field: format!("{topic}: x, y, heading"),
                });
                continue;
            };
            let speed = obj_f64(&v, &["speed"]).unwrap_or(0.0);
            camera.entry(m.log_time).or_default().push(Observation {
                fish: addr,
                pose: Pose { x, y, heading: h },
                speed,
            });
        } else if topic == SIM_OBSTACLE
            && let Some(p) = sim_obstacle_pose(&m.channel.message_encoding, &m.data)
        {
            obstacle.push((m.log_time, p));
        }
    }
    let mut frames = if !control.is_empty() {
        control
    } else {
        obstacle.sort_by_key(|(t, _)| *t);
        let mut out = Vec::with_capacity(camera.len());
        let mut k = 0;
        let mut current = None;
        for (t_ns, mut fish) in camera {
            while let Some(&(t, p)) = obstacle.get(k) {
                if t > t_ns {
                    break;
                }
                current = Some(p);
                k += 1;
            }
            fish.sort_by_key(|o| o.fish);
            fish.dedup_by_key(|o| o.fish);
            let f = Frame {
                t_us: t_ns / 1000,
                fish,
                obstacle: current,
            };
            match check_frame(f, &cfg) {
                Ok(f) => out.push(f),
                Err(r) => stats.reject(r),
            }
        }
        out
    };
    // In capture order; a repeated capture time keeps its first frame.
    frames.sort_by_key(|f| f.t_us);
    let mut order = Order::default();
    frames.retain(|f| order.admit(f.t_us, 0, stats));
    if frames.is_empty() {
        return Err(replay_err(match tail_error {
            Some(e) => format!("no camera frame before a read error: {e}"),
            None => format!(
                "no camera frames (expected a {} channel or the simulator's /fish_N/camera channels)",
                crate::log::FRAME_TOPIC
            ),
        }));
    }
    if tail_error.is_some() {
        *stats.rejected.entry("truncated_file").or_insert(0) += 1;
    }
    Ok(frames)
}

/// Applies the datagram rules to a frame read from a log.
fn check_frame(mut f: Frame, cfg: &PoseFeedConfig) -> Result<Frame, PoseReject> {
    let mut seen: Vec<u8> = Vec::with_capacity(f.fish.len());
    for (k, o) in f.fish.iter_mut().enumerate() {
        if o.fish == 0 || o.fish == 255 {
            return Err(PoseReject::BadId {
                field: format!("fish[{k}].fish"),
                value: o.fish.to_string(),
            });
        }
        if seen.contains(&o.fish) {
            return Err(PoseReject::DuplicateId { id: o.fish });
        }
        seen.push(o.fish);
        for (name, v) in [
            ("x", o.pose.x),
            ("y", o.pose.y),
            ("heading", o.pose.heading),
            ("speed", o.speed),
        ] {
            if !v.is_finite() {
                return Err(PoseReject::NotFinite {
                    field: format!("fish[{k}].{name}"),
                });
            }
        }
        position(o.pose.x, format!("fish[{k}].x"), cfg)?;
        position(o.pose.y, format!("fish[{k}].y"), cfg)?;
        o.pose.heading = wrap_angle(o.pose.heading);
    }
    if let Some(p) = &mut f.obstacle {
        if !(p.x.is_finite() && p.y.is_finite() && p.heading.is_finite()) {
            return Err(PoseReject::NotFinite {
                field: "obstacle".into(),
            });
        }
        p.heading = wrap_angle(p.heading);
    }
    Ok(f)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{PI, TAU};

    #[test]
    fn wrap_angle_lands_in_minus_pi_to_pi() {
        for a in [-10.0, -PI, -1.0, 0.0, 1.0, PI, 3.5, 100.0] {
            let w = wrap_angle(a);
            assert!(w > -PI - 1e-12 && w <= PI + 1e-12, "{a} -> {w}");
            assert!(((a - w) / TAU - ((a - w) / TAU).round()).abs() < 1e-9);
        }
        assert_eq!(wrap_angle(-PI), PI);
    }

    #[test]
    fn a_valid_datagram_parses() {
        let f = parse_datagram(
            br#"{"v":1,"t_us":123,"fish":[{"id":1,"x":0.5,"y":1.0,"heading":0.1,"speed":0.2}],"obstacle":{"x":1,"y":2,"heading":0}}"#,
            &PoseFeedConfig::default(),
        )
        .unwrap();
        assert_eq!(f.t_us, 123);
        assert_eq!(f.fish.len(), 1);
        assert_eq!(f.fish[0].fish, 1);
        assert_eq!(f.fish[0].speed, 0.2);
        assert_eq!(f.obstacle.unwrap().y, 2.0);
    }

    #[test]
    fn every_kind_of_bad_datagram_has_its_reason() {
        let cfg = PoseFeedConfig {
            fish: Some(vec![1, 2]),
            ..Default::default()
        };
        let cases: [(&[u8], &str); 15] = [
            (b"\xff\xfe", "not_json"),
            (b"[1,2]", "not_json"),
            (b"{\"t_us\":1,", "not_json"),
            (br#"{"t_us":1,"fish":[{"id":1,"x":NaN,"y":0,"heading":0}]}"#, "not_finite"),
            (br#"{"fish":[]}"#, "missing_field"),
            (br#"{"t_us":-1,"fish":[]}"#, "wrong_type"),
            (br#"{"t_us":1,"fish":[],"extra":0}"#, "unknown_field"),
            (br#"{"v":2,"t_us":1,"fish":[]}"#, "version"),
            (br#"{"t_us":1,"fish":[{"id":0,"x":0,"y":0,"heading":0}]}"#, "bad_id"),
            (br#"{"t_us":1,"fish":[{"id":300,"x":0,"y":0,"heading":0}]}"#, "bad_id"),
            (br#"{"t_us":1,"fish":[{"id":3,"x":0,"y":0,"heading":0}]}"#, "unknown_fish"),
            (
                br#"{"t_us":1,"fish":[{"id":1,"x":0,"y":0,"heading":0},{"id":1,"x":0,"y":0,"heading":0}]}"#,
                "duplicate_id",
            ),
            (br#"{"t_us":1,"fish":[{"id":1,"x":1e9,"y":0,"heading":0}]}"#, "out_of_range"),
            (br#"{"t_us":1,"fish":[{"id":1,"x":0,"y":0,"heading":0,"speed":-1}]}"#, "out_of_range"),
            (br#"{"t_us":1,"fish":[{"id":1,"x":"0","y":0,"heading":0}]}"#, "wrong_type"),
        ];
        for (bytes, kind) in cases {
            match parse_datagram(bytes, &cfg) {
                Err(r) => assert_eq!(r.kind(), kind, "{}: {r}", String::from_utf8_lossy(bytes)),
                Ok(f) => panic!("{} accepted: {f:?}", String::from_utf8_lossy(bytes)),
            }
        }
    }

    fn frame_with(fish: Vec<Observation>, obstacle: Option<Pose>) -> Frame {
        Frame {
            t_us: 1_250_000,
            fish,
            obstacle,
        }
    }

    fn obs(fish: u8, x: f64, y: f64, heading: f64, speed: f64) -> Observation {
        Observation {
            fish,
            pose: Pose { x, y, heading },
            speed,
        }
    }

    #[test]
    fn encoded_datagrams_parse_back_to_the_same_frame() {
        let cfg = PoseFeedConfig::default();
        let f = frame_with(
            vec![
                obs(1, 0.5, 1.0, 0.1, 0.2),
                obs(254, 1.2345678901234567, 1e-9, -3.0, 0.0),
                obs(7, -0.0, 999.999_999_999, PI, 1e-300),
            ],
            Some(Pose {
                x: 1.5,
                y: 1.0,
                heading: -0.001,
            }),
        );
        let bytes = encode_datagram(&f).unwrap();
        assert_eq!(parse_datagram(&bytes, &cfg).unwrap(), f);
        // No fish, no obstacle; and the text is what docs/control.md shows.
        let empty = frame_with(vec![], None);
        let bytes = encode_datagram(&empty).unwrap();
        assert_eq!(
            std::str::from_utf8(&bytes).unwrap(),
            r#"{"v":1,"t_us":1250000,"fish":[],"obstacle":null}"#
        );
        assert_eq!(parse_datagram(&bytes, &cfg).unwrap(), empty);
        // A heading outside (-pi, pi] comes back wrapped.
        let wide = frame_with(vec![obs(3, 0.0, 0.0, 4.0, 0.0)], None);
        let back = parse_datagram(&encode_datagram(&wide).unwrap(), &cfg).unwrap();
        assert_eq!(back.fish[0].pose.heading, wrap_angle(4.0));
        // 254 fish still encode (and parse); 255 do not.
        let many: Vec<Observation> = (1..=254).map(|a| obs(a, 0.1, 0.2, 0.3, 0.4)).collect();
        let f = frame_with(many.clone(), None);
        assert_eq!(
            parse_datagram(&encode_datagram(&f).unwrap(), &cfg).unwrap(),
            f
        );
        let mut too_many = many;
        too_many.push(obs(1, 0.0, 0.0, 0.0, 0.0));
        assert_eq!(
            encode_datagram(&frame_with(too_many, None))
                .unwrap_err()
                .kind(),
            "too_many_fish"
        );
    }

    #[test]
    fn frames_the_reader_would_reject_are_not_encoded() {
        let cases = [
            (obs(1, f64::NAN, 0.0, 0.0, 0.0), "not_finite", "fish[0].x"),
            (
                obs(1, 0.0, f64::INFINITY, 0.0, 0.0),
                "not_finite",
                "fish[0].y",
            ),
            (
                obs(1, 0.0, 0.0, f64::NAN, 0.0),
                "not_finite",
                "fish[0].heading",
            ),
            (
                obs(1, 0.0, 0.0, 0.0, f64::NAN),
                "not_finite",
                "fish[0].speed",
            ),
            (obs(0, 0.0, 0.0, 0.0, 0.0), "bad_id", "fish[0].id"),
            (obs(255, 0.0, 0.0, 0.0, 0.0), "bad_id", "fish[0].id"),
            (obs(1, 0.0, 0.0, 0.0, -0.1), "out_of_range", "fish[0].speed"),
        ];
        for (o, kind, field) in cases {
            let e = encode_datagram(&frame_with(vec![o], None)).unwrap_err();
            assert_eq!(e.kind(), kind, "{o:?}: {e}");
            assert!(e.to_string().contains(field), "{e}");
        }
        let twice = frame_with(vec![obs(2, 0.0, 0.0, 0.0, 0.0); 2], None);
        assert_eq!(encode_datagram(&twice).unwrap_err().kind(), "duplicate_id");
        let bad_ob = frame_with(
            vec![],
            Some(Pose {
                x: 0.0,
                y: 0.0,
                heading: f64::NEG_INFINITY,
            }),
        );
        let e = encode_datagram(&bad_ob).unwrap_err();
        assert_eq!(e.kind(), "not_finite");
        assert!(e.to_string().contains("obstacle.heading"), "{e}");
    }

    #[test]
    fn stale_frames_are_dropped_until_a_resync() {
        let mut stats = PoseStats::default();
        let mut o = Order::default();
        assert!(o.admit(10, 3, &mut stats));
        assert!(!o.admit(10, 3, &mut stats));
        assert!(!o.admit(5, 3, &mut stats));
        assert!(o.admit(11, 3, &mut stats));
        assert!(!o.admit(1, 3, &mut stats));
        assert!(!o.admit(2, 3, &mut stats));
        assert!(o.admit(3, 3, &mut stats)); // third stale in a row: resync
        assert_eq!(stats.rejected("stale"), 4);
        assert_eq!(stats.resyncs, 1);
    }
}
