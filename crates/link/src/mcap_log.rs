//! MCAP logs written by Foxglove's own SDK (the `foxglove` crate), so that
//! Foxglove reads every channel as it is (issue 13, docs/foxglove.md).
//!
//! A [`McapLogger`] is an MCAP sink of a [`foxglove::Context`] of its own
//! (never the SDK's global one, so two logs written at once do not mix).
//! Channels are typed:
//!
//! - Foxglove's well-known messages (`foxglove.Log`, `foxglove.FrameTransform`,
//!   ...) are the SDK's protobuf types ([`foxglove::messages`]), with the
//!   schemas the SDK ships: [`McapLogger::channel`].
//! - The project's own messages ([`LinkPacket`], [`Telemetry`], the
//!   controller's types in `shoal-control`) are JSON with a JSON schema that
//!   schemars derives from the Rust type (`#[derive(Serialize, JsonSchema)]`;
//!   the SDK inlines every definition, draft-07): [`json_channel`]. No schema
//!   is written by hand.
//!
//! Every message is logged at a time the caller gives (ns; log time =
//! publish time), and nothing the SDK writes reads the wall clock (the
//! header names the library, `foxglove-sdk-rust/<version> mcap-rust/<version>`,
//! chunks are not compressed): the same inputs give the same bytes. Channels
//! and schemas reach the file with their first message, so a channel that
//! never logs is not in it.
//!
//! A log that may be cut short (a process killed with SIGKILL, a power cut)
//! is opened with [`McapLogger::create_streaming`]: small chunks, each
//! written whole, and [`McapLogger::flush`] (called by the writer at least
//! once a second) ends the open chunk and flushes the file. Everything before
//! the last flush is then on disk as complete records, which a reader that
//! tolerates a missing summary and footer reads back
//! (`mcap::MessageStream::new_with_options` with
//! `mcap::read::Options::IgnoreEndMagic`, or `mcap recover`).
//!
//! The SDK reports a failed write of a message through `tracing`, not to the
//! caller; a broken file fails again, and is reported, at
//! [`McapLogger::flush`] and [`McapLogger::finish`].
//!
//! ```
//! use foxglove::messages::FrameTransform;
//! use shoal_link::mcap_log::{McapLogger, stamp};
//! let mut log = McapLogger::new(std::io::Cursor::new(Vec::new())).unwrap();
//! let tf = log.channel::<FrameTransform>("/tf");
//! let t = 1_500_000_000; // ns
//! let msg = FrameTransform {
//!     timestamp: Some(stamp(t)),
//!     parent_frame_id: "tank".into(),
//!     child_frame_id: "fish_0".into(),
//!     ..Default::default()
//! };
//! log.log(&tf, t, &msg);
//! assert_eq!(log.message_count(), 1);
//! let bytes = log.finish().unwrap().into_inner();
//! assert_eq!(&bytes[..8], b"\x89MCAP0\r\n");
//! ```

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::Path;
use std::sync::Arc;

use foxglove::messages::{Log, Timestamp, log};
use foxglove::{Channel, Context, Encode, McapWriteOptions, McapWriterHandle};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::frame::Packet;

/// Foxglove's SDK as this crate uses it (message types, channels,
/// contexts), so that users name the same version.
pub use foxglove;

/// The MCAP profile of shoal's logs (the spec's registered profiles are
/// ROS's; these files mix protobuf and JSON channels of their own).
pub const PROFILE: &str = "shoal";
/// Target size of a chunk of a streaming log ([`Chunking::Streaming`]).
pub const STREAMING_CHUNK_SIZE: u64 = 4096;
/// Schema name of logged link packets ([`LinkPacket`]).
pub const PACKET_SCHEMA_NAME: &str = "shoal.link.Packet";
/// Schema name of robot telemetry ([`Telemetry`]).
pub const TELEMETRY_SCHEMA_NAME: &str = "shoal.Telemetry";

/// A time as Foxglove reads it in JSON messages (`{sec, nsec}`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
pub struct Time {
    /// Whole seconds.
    pub sec: u32,
    /// Nanoseconds, < 1e9.
    pub nsec: u32,
}

impl Time {
    /// From nanoseconds (seconds saturate at `u32::MAX`).
    pub fn from_ns(t_ns: u64) -> Self {
        Time {
            sec: u32::try_from(t_ns / 1_000_000_000).unwrap_or(u32::MAX),
            nsec: (t_ns % 1_000_000_000) as u32,
        }
    }
}

/// The protobuf timestamp of `t_ns` (seconds saturate at `u32::MAX`), for
/// the `timestamp` of [`foxglove::messages`].
pub fn stamp(t_ns: u64) -> Timestamp {
    let t = Time::from_ns(t_ns);
    Timestamp::new(t.sec, t.nsec)
}

/// The logged form of a link [`Packet`] (`/link/tx`, `/link/rx`; schema
/// [`PACKET_SCHEMA_NAME`]): the header, the message's name and decoded
/// fields (as `shoal link decode --json`) and the wire bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LinkPacket {
    /// When it was sent or received (the log time).
    pub timestamp: Time,
    /// Source address.
    pub src: u8,
    /// Destination address.
    pub dst: u8,
    /// Sequence number.
    pub seq: u8,
    /// Header flags.
    pub flags: u8,
    /// Session epoch.
    pub epoch: u8,
    /// Message name (`set_gait`, `stop`, `heartbeat`, ...).
    pub message: String,
    /// The message's decoded fields (as `shoal link decode --json`, without
    /// `type`).
    pub fields: BTreeMap<String, serde_json::Value>,
    /// The frame as on the wire (COBS with its delimiter), hex.
    pub wire_hex: String,
}

impl LinkPacket {
    /// The logged form of `p` at `t_ns`; fails only if `p` cannot be
    /// encoded (a field out of range).
    pub fn new(t_ns: u64, p: &Packet) -> Result<Self> {
        let mut fields: BTreeMap<String, serde_json::Value> =
            match crate::json::message_to_json(&p.message) {
                serde_json::Value::Object(m) => m.into_iter().collect(),
                _ => BTreeMap::new(),
            };
        let message = match fields.remove("type") {
            Some(serde_json::Value::String(s)) => s,
            _ => String::new(),
        };
        let mut buf = [0u8; crate::frame::MAX_WIRE];
        let n = p.encode(&mut buf)?;
        Ok(LinkPacket {
            timestamp: Time::from_ns(t_ns),
            src: p.header.src,
            dst: p.header.dst,
            seq: p.header.seq,
            flags: p.header.flags,
            epoch: p.header.epoch,
            message,
            fields,
            wire_hex: crate::json::to_hex(&buf[..n]),
        })
    }
}

/// Telemetry of one fish for the Plot panel (phases, frequency, offset, joint
/// angles, commands): thesis eqs. (3.3)-(3.8). Schema [`TELEMETRY_SCHEMA_NAME`].
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Telemetry {
    /// Time stamp.
    pub timestamp: Time,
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

/// A JSON channel of `T` on `ctx` whose schema is the one schemars derives
/// for `T` (through the SDK's `Encode`), named `schema_name` (e.g.
/// `shoal.link.Packet`) rather than by the Rust path.
pub fn json_channel<T: Serialize + JsonSchema>(
    ctx: &Arc<Context>,
    topic: &str,
    schema_name: &str,
) -> Channel<T> {
    let schema = <T as Encode>::get_schema().map(|mut s| {
        s.name = schema_name.to_string();
        s
    });
    ctx.channel_builder(topic).schema(schema).build()
}

/// A `foxglove.Log` message: `level` 1 debug, 2 info, 3 warning, 4 error,
/// 5 fatal (anything else: unknown).
pub fn text_message(t_ns: u64, level: u8, name: &str, text: &str) -> Log {
    let level = match level {
        1 => log::Level::Debug,
        2 => log::Level::Info,
        3 => log::Level::Warning,
        4 => log::Level::Error,
        5 => log::Level::Fatal,
        _ => log::Level::Unknown,
    };
    Log {
        timestamp: Some(stamp(t_ns)),
        level: level as i32,
        message: text.to_string(),
        name: name.to_string(),
        file: String::new(),
        line: 0,
    }
}

/// How a log's messages are grouped into chunks.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Chunking {
    /// The SDK's default chunks (1 MiB): for a log finished by the program.
    #[default]
    Whole,
    /// Chunks of about [`STREAMING_CHUNK_SIZE`] bytes, each kept in memory
    /// and written whole when it is full or at [`McapLogger::flush`] (no
    /// chunk header with an unknown length is ever on disk, the writer never
    /// seeks back), so that the file is always a sequence of complete
    /// records up to the last write: for a log that may be cut short.
    Streaming,
}

impl Chunking {
    fn options(self) -> McapWriteOptions {
        let o = McapWriteOptions::new().compression(None).profile(PROFILE);
        match self {
            Chunking::Whole => o,
            Chunking::Streaming => o
                .chunk_size(Some(STREAMING_CHUNK_SIZE))
                .disable_seeking(true),
        }
    }
}

/// An MCAP file written by the Foxglove SDK from the channels of one
/// [`Context`]; see the module documentation.
pub struct McapLogger<W: Write + Seek + Send + 'static> {
    ctx: Arc<Context>,
    writer: McapWriterHandle<W>,
    packets: BTreeMap<String, Channel<LinkPacket>>,
    messages: u64,
}

impl McapLogger<BufWriter<File>> {
    /// Creates (truncates) the file at `path`.
    pub fn create(path: impl AsRef<Path>) -> Result<Self> {
        let f = File::create(path.as_ref())?;
        McapLogger::new(BufWriter::new(f))
    }

    /// Creates (truncates) the file at `path` for a log that may be cut
    /// short ([`Chunking::Streaming`]; call [`McapLogger::flush`] regularly).
    pub fn create_streaming(path: impl AsRef<Path>) -> Result<Self> {
        let f = File::create(path.as_ref())?;
        McapLogger::new_streaming(BufWriter::new(f))
    }
}

impl<W: Write + Seek + Send + 'static> McapLogger<W> {
    /// Starts an MCAP file on `w` in a new context (profile [`PROFILE`],
    /// uncompressed 1 MiB chunks).
    pub fn new(w: W) -> Result<Self> {
        Self::with_context(&Context::new(), w, Chunking::Whole)
    }

    /// Starts an MCAP file on `w` in a new context that stays readable if
    /// the process dies ([`Chunking::Streaming`]). Call
    /// [`flush`](Self::flush) regularly (e.g. every half second).
    pub fn new_streaming(w: W) -> Result<Self> {
        Self::with_context(&Context::new(), w, Chunking::Streaming)
    }

    /// Starts an MCAP file on `w` as a sink of `ctx`: every channel of
    /// `ctx` (present and future) is logged into it, beside the context's
    /// other sinks (e.g. the live view, [`crate::live`]).
    pub fn with_context(ctx: &Arc<Context>, w: W, chunking: Chunking) -> Result<Self> {
        let writer = ctx.mcap_writer_with_options(chunking.options()).create(w)?;
        Ok(McapLogger {
            ctx: Arc::clone(ctx),
            writer,
            packets: BTreeMap::new(),
            messages: 0,
        })
    }

    /// The context the file is a sink of (for a live view of the same
    /// channels, [`crate::live::LiveServer::start`]).
    pub fn context(&self) -> &Arc<Context> {
        &self.ctx
    }

    /// A channel `topic` of `T` in this log's context, with `T`'s own
    /// schema and encoding: for Foxglove's protobuf messages
    /// (`channel::<foxglove::messages::Log>("/events")`). For the
    /// project's JSON types use [`McapLogger::json_channel`], which names
    /// the schema. The same topic and type give the same channel.
    pub fn channel<T: Encode>(&self, topic: &str) -> Channel<T> {
        self.ctx.channel_builder(topic).build()
    }

    /// A JSON channel `topic` of `T` in this log's context with the schema
    /// schemars derives for `T`, named `schema_name` ([`json_channel`]).
    pub fn json_channel<T: Serialize + JsonSchema>(
        &self,
        topic: &str,
        schema_name: &str,
    ) -> Channel<T> {
        json_channel(&self.ctx, topic, schema_name)
    }

    /// Logs `msg` on `channel` (a channel of this log's context) at `t_ns`
    /// (log and publish time).
    pub fn log<T: Encode>(&mut self, channel: &Channel<T>, t_ns: u64, msg: &T) {
        channel.log_with_time(msg, t_ns);
        self.messages += 1;
    }

    /// Logs a `foxglove.Log` message on `channel` ([`text_message`]).
    pub fn log_text(
        &mut self,
        channel: &Channel<Log>,
        t_ns: u64,
        level: u8,
        name: &str,
        text: &str,
    ) {
        self.log(channel, t_ns, &text_message(t_ns, level, name, text));
    }

    /// Logs a link packet ([`LinkPacket`]) on the `shoal.link.Packet`
    /// channel `topic` (made on first use).
    pub fn log_packet(&mut self, topic: &str, t_ns: u64, packet: &Packet) -> Result<()> {
        let msg = LinkPacket::new(t_ns, packet)?;
        if !self.packets.contains_key(topic) {
            let ch = json_channel(&self.ctx, topic, PACKET_SCHEMA_NAME);
            self.packets.insert(topic.to_string(), ch);
        }
        if let Some(ch) = self.packets.get(topic) {
            ch.log_with_time(&msg, t_ns);
            self.messages += 1;
        }
        Ok(())
    }

    /// Writes a metadata record `name` (an empty map writes nothing).
    pub fn write_metadata(&self, name: &str, metadata: BTreeMap<String, String>) -> Result<()> {
        self.writer.write_metadata(name, metadata)?;
        Ok(())
    }

    /// Ends the open chunk (if any) and flushes the underlying writer, so
    /// that every message logged so far is in complete records.
    pub fn flush(&mut self) -> Result<()> {
        self.writer.flush()?;
        Ok(())
    }

    /// Number of messages logged so far.
    pub fn message_count(&self) -> u64 {
        self.messages
    }

    /// Ends the file (summary, footer), leaves the context and returns the
    /// underlying writer (flush it: a `BufWriter` may still hold bytes).
    pub fn finish(self) -> Result<W> {
        Ok(self.writer.close()?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode;
    use foxglove::messages::FrameTransform;
    use std::io::Cursor;
    use std::sync::Mutex;

    fn sample() -> Vec<u8> {
        let mut log = McapLogger::new(Cursor::new(Vec::new())).unwrap();
        let tf = log.channel::<FrameTransform>("/tf");
        let ev = log.channel::<Log>("/events");
        let tel = log.json_channel::<Telemetry>("/telemetry", TELEMETRY_SCHEMA_NAME);
        let mut meta = BTreeMap::new();
        meta.insert("k".to_string(), "v".to_string());
        log.write_metadata("shoal", meta).unwrap();
        for k in 0..10u64 {
            let t = k * 100_000_000;
            let m = FrameTransform {
                timestamp: Some(stamp(t)),
                parent_frame_id: "tank".into(),
                child_frame_id: "fish_0".into(),
                translation: Some(foxglove::messages::Vector3 {
                    x: k as f64,
                    y: 0.0,
                    z: 0.0,
                }),
                rotation: None,
            };
            log.log(&tf, t, &m);
            let tm = Telemetry {
                timestamp: Time::from_ns(t),
                nu: 1.0,
                ..Default::default()
            };
            log.log(&tel, t, &tm);
        }
        log.log_text(&ev, 5, 2, "link", "hello");
        log.log_packet(
            "/link/rx",
            7,
            &Packet::new(1, 2, 3, crate::Message::Stop).with_epoch(0xA5),
        )
        .unwrap();
        assert_eq!(log.message_count(), 22);
        log.finish().unwrap().into_inner()
    }

    #[test]
    fn deterministic_and_readable() {
        let a = sample();
        let b = sample();
        assert_eq!(a, b);
        let msgs: Vec<_> = mcap::MessageStream::new(&a)
            .unwrap()
            .map(|m| m.unwrap())
            .collect();
        assert_eq!(msgs.len(), 22);
        let tf: Vec<_> = msgs.iter().filter(|m| m.channel.topic == "/tf").collect();
        assert_eq!(tf.len(), 10);
        let s = tf[3].channel.schema.as_ref().unwrap();
        assert_eq!(s.name, "foxglove.FrameTransform");
        assert_eq!(s.encoding, "protobuf");
        assert_eq!(tf[3].channel.message_encoding, "protobuf");
        let m = FrameTransform::decode(&tf[3].data[..]).unwrap();
        assert_eq!(m.timestamp, Some(stamp(300_000_000)));
        assert_eq!(m.translation.unwrap().x, 3.0);
        let ev: Vec<_> = msgs
            .iter()
            .filter(|m| m.channel.topic == "/events")
            .collect();
        let e = Log::decode(&ev[0].data[..]).unwrap();
        assert_eq!((e.level, e.name.as_str()), (2, "link"));
        assert_eq!(e.message, "hello");
        let pk: Vec<_> = msgs
            .iter()
            .filter(|m| m.channel.topic == "/link/rx")
            .collect();
        let v: LinkPacket = serde_json::from_slice(&pk[0].data).unwrap();
        assert_eq!(v.message, "stop");
        assert_eq!(v.epoch, 0xA5);
        assert_eq!(v.timestamp, Time { sec: 0, nsec: 7 });
        // The wire bytes carry the epoch too (protocol version 2).
        let w = crate::json::from_hex(&v.wire_hex).unwrap();
        assert_eq!(Packet::decode_wire(&w).unwrap().header.epoch, 0xA5);
        let s = pk[0].channel.schema.as_ref().unwrap();
        assert_eq!(s.name, PACKET_SCHEMA_NAME);
        let schema: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        assert_eq!(schema["properties"]["epoch"]["type"], "integer");
        // Profile and metadata.
        let header = mcap::read::LinearReader::new(&a)
            .unwrap()
            .find_map(|r| match r.unwrap() {
                mcap::records::Record::Header(h) => Some(h),
                _ => None,
            })
            .unwrap();
        assert_eq!(header.profile, PROFILE);
        assert!(header.library.starts_with("foxglove-sdk-rust/"));
        let summary = mcap::Summary::read(&a).unwrap().unwrap();
        assert_eq!(summary.metadata_indexes.len(), 1);
    }

    /// Every JSON channel of shoal-link: the schema as the SDK writes it in
    /// the Schema record parses, is an object with properties, and has no
    /// `$ref` (Foxglove resolves none).
    #[test]
    fn json_schemas_are_objects_with_properties() {
        let a = sample();
        let summary = mcap::Summary::read(&a).unwrap().unwrap();
        let mut names = Vec::new();
        for s in summary.schemas.values() {
            if s.encoding != "jsonschema" {
                assert_eq!(s.encoding, "protobuf", "{}", s.name);
                continue;
            }
            names.push(s.name.clone());
            let v: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
            assert_eq!(v["type"], "object", "{}", s.name);
            assert!(v["properties"].is_object(), "{}", s.name);
            assert!(
                !String::from_utf8_lossy(&s.data).contains("$ref"),
                "{}",
                s.name
            );
        }
        names.sort();
        assert_eq!(names, [TELEMETRY_SCHEMA_NAME, PACKET_SCHEMA_NAME]);
        let c = summary
            .channels
            .values()
            .find(|c| c.topic == "/telemetry")
            .unwrap();
        assert_eq!(c.message_encoding, "json");
    }

    /// An in-memory file whose bytes the test can look at while the log
    /// writes it (appends only: a streaming log never seeks back).
    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Shared {
        fn bytes(&self) -> Vec<u8> {
            self.0.lock().unwrap().clone()
        }
    }

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().unwrap().extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    impl Seek for Shared {
        fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
            let len = self.0.lock().unwrap().len() as u64;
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
        let ev = log.channel::<Log>("/events");
        let opts = mcap::read::Options::IgnoreEndMagic.into();
        let mut cuts = 0;
        for k in 0..300u64 {
            log.log_text(&ev, k, 2, "test", &format!("message {k}"));
            if k % 37 == 36 {
                log.flush().unwrap();
                let bytes = file.bytes();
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
        log.finish().unwrap();
        let bytes = file.bytes();
        let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
        // Several chunks were written (4 KiB each), none of them open.
        assert!(
            summary.chunk_indexes.len() > 8,
            "{}",
            summary.chunk_indexes.len()
        );
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 300);
    }

    /// Two logs at once in their own contexts do not see each other's
    /// channels.
    #[test]
    fn logs_do_not_mix() {
        let mut a = McapLogger::new(Cursor::new(Vec::new())).unwrap();
        let mut b = McapLogger::new(Cursor::new(Vec::new())).unwrap();
        let ca = a.channel::<Log>("/events");
        let cb = b.channel::<Log>("/events");
        a.log_text(&ca, 1, 2, "a", "only in a");
        b.log_text(&cb, 1, 2, "b", "only in b");
        b.log_text(&cb, 2, 2, "b", "only in b");
        let a = a.finish().unwrap().into_inner();
        let b = b.finish().unwrap().into_inner();
        assert_eq!(mcap::MessageStream::new(&a).unwrap().count(), 1);
        assert_eq!(mcap::MessageStream::new(&b).unwrap().count(), 2);
    }
}
