//! MCAP logging with JSON-schema channels that Foxglove understands.
//!
//! Shared by the link (traffic, telemetry, events) and the simulator (poses,
//! joint angles, commands, phases, obstacles). Every message is JSON
//! (`message_encoding = "json"`, `schema encoding = "jsonschema"`); times are
//! given by the caller in nanoseconds, so the same inputs always give the same
//! bytes (no wall clock is read, chunks are not compressed).
//!
//! A log that may be cut short (a process killed with SIGKILL, a power cut)
//! is opened with [`McapLogger::create_streaming`]: small chunks, each
//! written whole, and [`McapLogger::flush`] (called by the writer at least
//! once a second) ends the open chunk and flushes the file. Everything before
//! the last flush is then on disk as complete records, which a reader that
//! tolerates a missing summary and footer reads back
//! ([`mcap::MessageStream::new_with_options`] with
//! `mcap::read::Options::IgnoreEndMagic`, or `mcap recover`).
//!
//! ```
//! use shoal_link::mcap_log::{McapLogger, foxglove};
//! let mut log = McapLogger::new(std::io::Cursor::new(Vec::new())).unwrap();
//! let tf = log.add_foxglove_channel("/tf", foxglove::Schema::FrameTransform).unwrap();
//! let t = 1_500_000_000; // ns
//! log.write(tf, t, &foxglove::FrameTransform::planar(t, "tank", "fish_0", 0.5, 0.2, 0.3)).unwrap();
//! let bytes = log.finish().unwrap().into_inner();
//! assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;

use serde::Serialize;
use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::frame::Packet;

/// Identifies a channel of a [`McapLogger`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ChannelId(pub u16);

/// An MCAP writer of JSON messages on JSON-schema channels.
pub struct McapLogger<W: Write + Seek> {
    writer: mcap::Writer<W>,
    sequence: BTreeMap<u16, u32>,
    topics: BTreeMap<String, u16>,
    messages: u64,
}

/// Target size of a chunk of a streaming log ([`McapLogger::new_streaming`]).
pub const STREAMING_CHUNK_SIZE: u64 = 4096;

impl McapLogger<BufWriter<File>> {
    /// Creates (truncates) the file at `path`.
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        let f = File::create(path.as_ref())?;
        McapLogger::new(BufWriter::new(f))
    }

    /// Creates (truncates) the file at `path` for a log that may be cut
    /// short: see [`McapLogger::new_streaming`].
    pub fn create_streaming(path: impl AsRef<Path>) -> Result<Self> {
        let f = File::create(path.as_ref())?;
        McapLogger::new_streaming(BufWriter::new(f))
    }
}

impl<W: Write + Seek> McapLogger<W> {
    /// Starts an MCAP file on `w` (profile empty, uncompressed chunks).
    pub fn new(w: W) -> Result<Self> {
        Self::with_options(w, mcap::WriteOptions::new())
    }

    /// Starts an MCAP file on `w` that stays readable if the process dies:
    /// chunks of about [`STREAMING_CHUNK_SIZE`] bytes, each kept in memory
    /// and written whole when it is full or at [`flush`](Self::flush) (no
    /// chunk header with an unknown length is ever on disk), so that the
    /// file is always a sequence of complete records up to the last write.
    /// Call [`flush`](Self::flush) regularly (e.g. once a second).
    pub fn new_streaming(w: W) -> Result<Self> {
        Self::with_options(
            w,
            mcap::WriteOptions::new()
                .chunk_size(Some(STREAMING_CHUNK_SIZE))
                .disable_seeking(true),
        )
    }

    fn with_options(w: W, options: mcap::WriteOptions) -> Result<Self> {
        let writer = options.compression(None).profile("").create(w)?;
        Ok(McapLogger {
            writer,
            sequence: BTreeMap::new(),
            topics: BTreeMap::new(),
            messages: 0,
        })
    }

    /// Ends the open chunk (if any) and flushes the underlying writer, so
    /// that every message written so far is in complete records.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush()?;
        Ok(())
    }

    /// Number of messages written so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    /// Registers a channel `topic` whose messages follow `json_schema` (a
    /// JSON Schema document) under `schema_name` (e.g. `"foxglove.Log"`).
    /// Registering the same topic again returns the same channel.
    pub fn add_channel(
        &mut self,
        topic: &str,
        schema_name: &str,
        json_schema: &Value,
    ) -> Result<ChannelId> {
        if let Some(&id) = self.topics.get(topic) {
            return Ok(ChannelId(id));
        }
        let data = serde_json::to_vec(json_schema).map_err(|e| Error::Mcap(e.to_string()))?;
        let schema = self.writer.add_schema(schema_name, "jsonschema", &data)?;
        let id = self
            .writer
            .add_channel(schema, topic, "json", &BTreeMap::new())?;
        self.topics.insert(topic.to_string(), id);
        Ok(ChannelId(id))
    }

    /// Registers a channel with one of the Foxglove schemas.
    pub fn add_foxglove_channel(
        &mut self,
        topic: &str,
        schema: foxglove::Schema,
    ) -> Result<ChannelId> {
        self.add_channel(topic, schema.name(), &schema.json_schema())
    }

    /// Writes a JSON value on `channel` at time `t_ns` (log and publish time).
    pub fn write_json(&mut self, channel: ChannelId, t_ns: u64, message: &Value) -> Result<()> {
        let data = serde_json::to_vec(message).map_err(|e| Error::Mcap(e.to_string()))?;
        self.write_bytes(channel, t_ns, &data)
    }

    /// Writes any `Serialize` message (serialized as JSON) on `channel` at `t_ns`.
    pub fn write<T: Serialize>(
        &mut self,
        channel: ChannelId,
        t_ns: u64,
        message: &T,
    ) -> Result<()> {
        let data = serde_json::to_vec(message).map_err(|e| Error::Mcap(e.to_string()))?;
        self.write_bytes(channel, t_ns, &data)
    }

    fn write_bytes(&mut self, channel: ChannelId, t_ns: u64, data: &[u8]) -> Result<()> {
        let seq = self.sequence.entry(channel.0).or_insert(0);
        *seq = seq.wrapping_add(1);
        let header = mcap::records::MessageHeader {
            channel_id: channel.0,
            sequence: *seq,
            log_time: t_ns,
            publish_time: t_ns,
        };
        self.writer.write_to_known_channel(&header, data)?;
        self.messages += 1;
        Ok(())
    }

    /// Writes a `foxglove.Log` record on `channel` (level: 1 debug, 2 info,
    /// 3 warning, 4 error, 5 fatal).
    pub fn log(
        &mut self,
        channel: ChannelId,
        t_ns: u64,
        level: u8,
        name: &str,
        message: &str,
    ) -> Result<()> {
        self.write(
            channel,
            t_ns,
            &foxglove::Log {
                timestamp: foxglove::Time::from_ns(t_ns),
                level,
                message: message.to_string(),
                name: name.to_string(),
                file: String::new(),
                line: 0,
            },
        )
    }

    /// Writes a decoded link packet (JSON form of [`crate::json::packet_to_json`],
    /// plus the wire bytes as hex) on a `shoal.link.Packet` channel `topic`.
    pub fn log_packet(&mut self, topic: &str, t_ns: u64, packet: &Packet) -> Result<()> {
        let ch = self.add_channel(topic, PACKET_SCHEMA_NAME, &packet_schema())?;
        let mut v = crate::json::packet_to_json(packet);
        let mut buf = [0u8; crate::frame::MAX_WIRE];
        let n = packet.encode(&mut buf)?;
        if let Value::Object(m) = &mut v {
            m.insert(
                "wire_hex".into(),
                Value::String(crate::json::to_hex(&buf[..n])),
            );
            m.insert(
                "timestamp".into(),
                serde_json::to_value(foxglove::Time::from_ns(t_ns)).unwrap_or(Value::Null),
            );
        }
        self.write_json(ch, t_ns, &v)
    }

    /// Ends the file (summary, footer) and returns the underlying writer.
    pub fn finish(mut self) -> Result<W> {
        self.writer.finish()?;
        Ok(self.writer.into_inner())
    }
}

/// Schema name of logged link packets.
pub const PACKET_SCHEMA_NAME: &str = "shoal.link.Packet";
/// Schema name of robot telemetry ([`Telemetry`]).
pub const TELEMETRY_SCHEMA_NAME: &str = "shoal.Telemetry";

/// JSON schema of logged link packets.
pub fn packet_schema() -> Value {
    json!({
        "type": "object",
        "title": PACKET_SCHEMA_NAME,
        "properties": {
            "timestamp": foxglove::time_schema(),
            "type": {"type": "string"},
            "seq": {"type": "integer"}, "src": {"type": "integer"},
            "dst": {"type": "integer"}, "flags": {"type": "integer"},
            "epoch": {"type": "integer"},
            "wire_hex": {"type": "string"}
        }
    })
}

/// Telemetry of one fish for the Plot panel (phases, frequency, offset, joint
/// angles, commands): thesis eqs. (3.3)-(3.8).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Telemetry {
    /// Time stamp.
    pub timestamp: foxglove::Time,
    /// Fish id.
    pub fish: u32,
    /// Operating mode name.
    pub mode: String,
    /// Phases φ_i (rad).
    pub phase: Vec<f64>,
    /// Instantaneous frequency φ̇_1 / 2π (Hz).
    pub nu: f64,
    /// Offset state x_1 (rad).
    pub x: f64,
    /// Joint angles θ_i (rad).
    pub theta: Vec<f64>,
    /// Commanded ν (Hz).
    pub cmd_nu: f64,
    /// Commanded X (rad).
    pub cmd_x: f64,
}

/// JSON schema of [`Telemetry`].
pub fn telemetry_schema() -> Value {
    let arr = json!({"type": "array", "items": {"type": "number"}});
    json!({
        "type": "object",
        "title": TELEMETRY_SCHEMA_NAME,
        "properties": {
            "timestamp": foxglove::time_schema(),
            "fish": {"type": "integer"},
            "mode": {"type": "string"},
            "phase": arr, "theta": arr,
            "nu": {"type": "number"}, "x": {"type": "number"},
            "cmd_nu": {"type": "number"}, "cmd_x": {"type": "number"}
        }
    })
}

/// The Foxglove message types (JSON encoding) used by shoal, with their schemas.
pub mod foxglove {
    use serde::Serialize;
    use serde_json::{Value, json};

    /// The Foxglove schemas this module provides.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    pub enum Schema {
        /// `foxglove.FrameTransform`.
        FrameTransform,
        /// `foxglove.PosesInFrame`.
        PosesInFrame,
        /// `foxglove.SceneUpdate`.
        SceneUpdate,
        /// `foxglove.Log`.
        Log,
    }

    impl Schema {
        /// The schema name Foxglove recognizes.
        pub fn name(self) -> &'static str {
            match self {
                Schema::FrameTransform => "foxglove.FrameTransform",
                Schema::PosesInFrame => "foxglove.PosesInFrame",
                Schema::SceneUpdate => "foxglove.SceneUpdate",
                Schema::Log => "foxglove.Log",
            }
        }

        /// The JSON schema document.
        pub fn json_schema(self) -> Value {
            let t = time_schema();
            let v3 = vec3_schema();
            let q = json!({"type": "object", "properties": {
                "x": {"type": "number"}, "y": {"type": "number"},
                "z": {"type": "number"}, "w": {"type": "number"}}});
            let pose = json!({"type": "object", "properties": {"position": v3, "orientation": q}});
            let color = json!({"type": "object", "properties": {
                "r": {"type": "number"}, "g": {"type": "number"},
                "b": {"type": "number"}, "a": {"type": "number"}}});
            match self {
                Schema::FrameTransform => json!({
                    "title": "foxglove.FrameTransform", "type": "object",
                    "properties": {
                        "timestamp": t, "parent_frame_id": {"type": "string"},
                        "child_frame_id": {"type": "string"},
                        "translation": v3, "rotation": q
                    }
                }),
                Schema::PosesInFrame => json!({
                    "title": "foxglove.PosesInFrame", "type": "object",
                    "properties": {
                        "timestamp": t, "frame_id": {"type": "string"},
                        "poses": {"type": "array", "items": pose}
                    }
                }),
                Schema::SceneUpdate => json!({
                    "title": "foxglove.SceneUpdate", "type": "object",
                    "properties": {
                        "deletions": {"type": "array", "items": {"type": "object", "properties": {
                            "timestamp": t, "type": {"type": "integer"}, "id": {"type": "string"}}}},
                        "entities": {"type": "array", "items": {"type": "object", "properties": {
                            "timestamp": t, "frame_id": {"type": "string"}, "id": {"type": "string"},
                            "lifetime": t, "frame_locked": {"type": "boolean"},
                            "metadata": {"type": "array"},
                            "arrows": {"type": "array"}, "cylinders": {"type": "array"},
                            "triangles": {"type": "array"}, "models": {"type": "array"},
                            "cubes": {"type": "array", "items": {"type": "object", "properties": {
                                "pose": pose, "size": v3, "color": color}}},
                            "spheres": {"type": "array", "items": {"type": "object", "properties": {
                                "pose": pose, "size": v3, "color": color}}},
                            "lines": {"type": "array", "items": {"type": "object", "properties": {
                                "type": {"type": "integer"}, "pose": pose,
                                "thickness": {"type": "number"},
                                "scale_invariant": {"type": "boolean"},
                                "points": {"type": "array", "items": v3},
                                "color": color, "colors": {"type": "array"},
                                "indices": {"type": "array"}}}},
                            "texts": {"type": "array", "items": {"type": "object", "properties": {
                                "pose": pose, "billboard": {"type": "boolean"},
                                "font_size": {"type": "number"},
                                "scale_invariant": {"type": "boolean"},
                                "color": color, "text": {"type": "string"}}}}
                        }}}
                    }
                }),
                Schema::Log => json!({
                    "title": "foxglove.Log", "type": "object",
                    "properties": {
                        "timestamp": t, "level": {"type": "integer"},
                        "message": {"type": "string"}, "name": {"type": "string"},
                        "file": {"type": "string"}, "line": {"type": "integer"}
                    }
                }),
            }
        }
    }

    /// JSON schema of a `{sec, nsec}` time.
    pub fn time_schema() -> Value {
        json!({"type": "object", "properties": {
            "sec": {"type": "integer", "minimum": 0},
            "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}})
    }

    fn vec3_schema() -> Value {
        json!({"type": "object", "properties": {
            "x": {"type": "number"}, "y": {"type": "number"}, "z": {"type": "number"}}})
    }

    /// A time `{sec, nsec}`.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
    pub struct Time {
        /// Seconds.
        pub sec: u32,
        /// Nanoseconds, < 1e9.
        pub nsec: u32,
    }

    impl Time {
        /// From nanoseconds (seconds saturate at u32::MAX).
        pub fn from_ns(t_ns: u64) -> Self {
            Time {
                sec: (t_ns / 1_000_000_000).min(u32::MAX as u64) as u32,
                nsec: (t_ns % 1_000_000_000) as u32,
            }
        }
    }

    /// A 3-vector.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
    pub struct Vector3 {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
    }

    /// A unit quaternion.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize)]
    pub struct Quaternion {
        /// x.
        pub x: f64,
        /// y.
        pub y: f64,
        /// z.
        pub z: f64,
        /// w.
        pub w: f64,
    }

    impl Default for Quaternion {
        fn default() -> Self {
            Quaternion::from_yaw(0.0)
        }
    }

    impl Quaternion {
        /// Rotation by `yaw` (rad) about z: (0, 0, sin(yaw/2), cos(yaw/2)).
        pub fn from_yaw(yaw: f64) -> Self {
            let h = 0.5 * yaw;
            Quaternion {
                x: 0.0,
                y: 0.0,
                z: h.sin(),
                w: h.cos(),
            }
        }
    }

    /// A pose.
    #[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
    pub struct Pose {
        /// Position.
        pub position: Vector3,
        /// Orientation.
        pub orientation: Quaternion,
    }

    impl Pose {
        /// A planar pose (x, y, yaw) at z = 0.
        pub fn planar(x: f64, y: f64, yaw: f64) -> Self {
            Pose {
                position: Vector3 { x, y, z: 0.0 },
                orientation: Quaternion::from_yaw(yaw),
            }
        }
    }

    /// An RGBA color (components in [0, 1]).
    #[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
    pub struct Color {
        /// Red.
        pub r: f64,
        /// Green.
        pub g: f64,
        /// Blue.
        pub b: f64,
        /// Alpha.
        pub a: f64,
    }

    /// `foxglove.FrameTransform`: the pose of `child_frame_id` in `parent_frame_id`.
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct FrameTransform {
        /// Time stamp.
        pub timestamp: Time,
        /// Parent frame (e.g. "tank").
        pub parent_frame_id: String,
        /// Child frame (e.g. "fish_0").
        pub child_frame_id: String,
        /// Translation.
        pub translation: Vector3,
        /// Rotation.
        pub rotation: Quaternion,
    }

    impl FrameTransform {
        /// A planar transform (x, y in m, yaw in rad) at `t_ns`.
        pub fn planar(t_ns: u64, parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> Self {
            FrameTransform {
                timestamp: Time::from_ns(t_ns),
                parent_frame_id: parent.to_string(),
                child_frame_id: child.to_string(),
                translation: Vector3 { x, y, z: 0.0 },
                rotation: Quaternion::from_yaw(yaw),
            }
        }
    }

    /// `foxglove.PosesInFrame`: a trajectory.
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct PosesInFrame {
        /// Time stamp.
        pub timestamp: Time,
        /// Frame of the poses.
        pub frame_id: String,
        /// The poses.
        pub poses: Vec<Pose>,
    }

    /// A cube or sphere of a [`SceneEntity`].
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct ShapePrimitive {
        /// Center pose.
        pub pose: Pose,
        /// Size along x, y, z (m).
        pub size: Vector3,
        /// Color.
        pub color: Color,
    }

    /// A polyline of a [`SceneEntity`] (`type`: 0 line strip, 1 loop, 2 list).
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct LinePrimitive {
        /// 0 = LINE_STRIP, 1 = LINE_LOOP, 2 = LINE_LIST.
        #[serde(rename = "type")]
        pub kind: u8,
        /// Pose of the points' frame.
        pub pose: Pose,
        /// Thickness (m, or pixels if scale invariant).
        pub thickness: f64,
        /// Thickness in pixels.
        pub scale_invariant: bool,
        /// Points.
        pub points: Vec<Vector3>,
        /// Color.
        pub color: Color,
        /// Per-point colors (empty: use `color`).
        pub colors: Vec<Color>,
        /// Indices (empty: all points in order).
        pub indices: Vec<u32>,
    }

    /// A text label of a [`SceneEntity`].
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct TextPrimitive {
        /// Pose.
        pub pose: Pose,
        /// Face the camera.
        pub billboard: bool,
        /// Font size.
        pub font_size: f64,
        /// Font size in pixels.
        pub scale_invariant: bool,
        /// Color.
        pub color: Color,
        /// Text.
        pub text: String,
    }

    /// A key/value metadata pair.
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct KeyValuePair {
        /// Key.
        pub key: String,
        /// Value.
        pub value: String,
    }

    /// One entity of a [`SceneUpdate`] (unused primitive lists stay empty).
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct SceneEntity {
        /// Time stamp.
        pub timestamp: Time,
        /// Frame.
        pub frame_id: String,
        /// Unique id (replaces an entity with the same id).
        pub id: String,
        /// Lifetime (zero = forever).
        pub lifetime: Time,
        /// Whether the entity moves with its frame.
        pub frame_locked: bool,
        /// Metadata.
        pub metadata: Vec<KeyValuePair>,
        /// Arrows (unused).
        pub arrows: Vec<Value>,
        /// Cubes.
        pub cubes: Vec<ShapePrimitive>,
        /// Spheres.
        pub spheres: Vec<ShapePrimitive>,
        /// Cylinders (unused).
        pub cylinders: Vec<Value>,
        /// Lines.
        pub lines: Vec<LinePrimitive>,
        /// Triangles (unused).
        pub triangles: Vec<Value>,
        /// Texts.
        pub texts: Vec<TextPrimitive>,
        /// Models (unused).
        pub models: Vec<Value>,
    }

    /// A deletion in a [`SceneUpdate`] (`type` 0: by id, 1: all).
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct SceneEntityDeletion {
        /// Time stamp.
        pub timestamp: Time,
        /// 0 = MATCHING_ID, 1 = ALL.
        #[serde(rename = "type")]
        pub kind: u8,
        /// Id to delete.
        pub id: String,
    }

    /// `foxglove.SceneUpdate`: the tank, obstacles, paths.
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct SceneUpdate {
        /// Deletions.
        pub deletions: Vec<SceneEntityDeletion>,
        /// Entities.
        pub entities: Vec<SceneEntity>,
    }

    /// `foxglove.Log`: a text event.
    #[derive(Clone, Debug, Default, PartialEq, Serialize)]
    pub struct Log {
        /// Time stamp.
        pub timestamp: Time,
        /// 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
        pub level: u8,
        /// Message.
        pub message: String,
        /// Source name.
        pub name: String,
        /// Source file.
        pub file: String,
        /// Source line.
        pub line: u32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn sample() -> Vec<u8> {
        let mut log = McapLogger::new(Cursor::new(Vec::new())).unwrap();
        let tf = log
            .add_foxglove_channel("/tf", foxglove::Schema::FrameTransform)
            .unwrap();
        let ev = log
            .add_foxglove_channel("/events", foxglove::Schema::Log)
            .unwrap();
        let tel = log
            .add_channel("/telemetry", TELEMETRY_SCHEMA_NAME, &telemetry_schema())
            .unwrap();
        assert_eq!(
            log.add_foxglove_channel("/tf", foxglove::Schema::FrameTransform)
                .unwrap(),
            tf
        );
        for k in 0..10u64 {
            let t = k * 100_000_000;
            log.write(
                tf,
                t,
                &foxglove::FrameTransform::planar(t, "tank", "fish_0", k as f64, 0.0, 0.1),
            )
            .unwrap();
            log.write_json(tel, t, &json!({"nu": 1.0, "fish": 0}))
                .unwrap();
        }
        log.log(ev, 5, 2, "link", "hello").unwrap();
        log.log_packet(
            "/link/rx",
            7,
            &Packet::new(1, 2, 3, crate::Message::Stop).with_epoch(0xA5),
        )
        .unwrap();
        log.finish().unwrap().into_inner()
    }

    #[test]
    fn deterministic_and_readable() {
        let a = sample();
        let b = sample();
        assert_eq!(a, b);
        // Read back with the mcap crate's reader.
        let msgs: Vec<_> = mcap::MessageStream::new(&a)
            .unwrap()
            .map(|m| m.unwrap())
            .collect();
        assert_eq!(msgs.len(), 22);
        let tf: Vec<_> = msgs.iter().filter(|m| m.channel.topic == "/tf").collect();
        assert_eq!(tf.len(), 10);
        let s = tf[3].channel.schema.as_ref().unwrap();
        assert_eq!(s.name, "foxglove.FrameTransform");
        assert_eq!(s.encoding, "jsonschema");
        let v: Value = serde_json::from_slice(&tf[3].data).unwrap();
        assert_eq!(v["timestamp"]["nsec"], 300_000_000);
        assert_eq!(v["translation"]["x"], 3.0);
        assert!((v["rotation"]["z"].as_f64().unwrap() - 0.05f64.sin()).abs() < 1e-15);
        let pk: Vec<_> = msgs
            .iter()
            .filter(|m| m.channel.topic == "/link/rx")
            .collect();
        let v: Value = serde_json::from_slice(&pk[0].data).unwrap();
        assert_eq!(v["message"]["type"], "stop");
        assert_eq!(v["epoch"], 0xA5);
        // The wire bytes carry the epoch too (protocol version 2).
        let w = crate::json::from_hex(v["wire_hex"].as_str().unwrap()).unwrap();
        assert_eq!(Packet::decode_wire(&w).unwrap().header.epoch, 0xA5);
        let s = pk[0].channel.schema.as_ref().unwrap();
        let schema: Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["properties"]["epoch"]["type"], "integer");
    }

    /// An in-memory file whose bytes the test can look at while the log
    /// writes it (appends only: a streaming log never seeks back).
    #[derive(Clone, Default)]
    struct Shared(std::rc::Rc<std::cell::RefCell<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.borrow_mut().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for Shared {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            let len = self.0.borrow().len() as u64;
            match pos {
                std::io::SeekFrom::Current(0) | std::io::SeekFrom::End(0) => Ok(len),
                std::io::SeekFrom::Start(p) if p == len => Ok(len),
                _ => Err(std::io::Error::other("a streaming log must not seek")),
            }
        }
    }

    /// A streaming log cut right after a flush (as a SIGKILL would leave it)
    /// reads back, with a reader that ignores the missing end, with every
    /// message written before the flush; a finished one has its summary.
    #[test]
    fn streaming_log_survives_being_cut_after_a_flush() {
        let file = Shared::default();
        let mut log = McapLogger::new_streaming(file.clone()).unwrap();
        let ev = log
            .add_foxglove_channel("/events", foxglove::Schema::Log)
            .unwrap();
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        let mut cuts = 0;
        for k in 0..300u64 {
            log.log(ev, k, 2, "test", &format!("message {k}")).unwrap();
            if k % 37 == 36 {
                log.flush().unwrap();
                let bytes = file.0.borrow().clone();
                let read: Vec<u64> = mcap::MessageStream::new_with_options(&bytes, opts)
                    .unwrap()
                    .map(|m| m.unwrap().log_time)
                    .collect();
                assert_eq!(read, (0..=k).collect::<Vec<_>>());
                cuts += 1;
            }
        }
        assert_eq!(log.message_count(), 300);
        assert_eq!(cuts, 8);
        // Several chunks were written (4 KiB each), none of them open.
        log.finish().unwrap();
        let bytes = file.0.borrow().clone();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        assert!(
            summary.chunk_indexes.len() > 8,
            "{}",
            summary.chunk_indexes.len()
        );
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 300);
    }
}
