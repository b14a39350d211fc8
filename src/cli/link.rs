//! `shoal link`: encode and decode frames (hex, for firmware debugging), the
//! phase-broadcast budget, a live traffic monitor and a simulated session.
//! The protocol is documented in `docs/link-protocol.md`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use clap::{Args, Subcommand};
use serde_json::json;
use shoal_fish::simulate::{GaitStep, SimLinkConfig, SimulateError, simulate_link};
use shoal_link::json::{from_hex, packet_to_json, to_hex};
use shoal_link::mcap_log::McapLogger;
use shoal_link::transport::{SerialTransport, Transport};
use shoal_link::{
    Ack, AckResult, Angle, BudgetConfig, Decoder, Feedback, Freq, Header, Heartbeat, MAX_WIRE,
    Message, Mode, Packet, Phase, Phase16, SPECS, SetCpg, SetGait, SetHeading, TimeSync, Voltage,
};

use super::{CliError, CliResult};

/// Arguments of `shoal link`.
#[derive(Debug, Args)]
pub struct LinkArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: LinkCommand,
}

/// The `shoal link` subcommands.
#[derive(Debug, Subcommand)]
pub enum LinkCommand {
    /// Encode one message and print its wire bytes as hex.
    Encode(EncodeArgs),
    /// Decode hex wire bytes (one frame, or a stream with --stream).
    Decode(DecodeArgs),
    /// Maximum phase-broadcast rate per fish for a baud rate (shared channel).
    Budget(BudgetArgs),
    /// Decode and print live traffic from a serial port.
    Monitor(MonitorArgs),
    /// Run a host and robots (shoal-fish's on-board program) on the simulated radio (simulated time).
    Simulate(SimulateArgs),
}

/// Header options shared by every message.
#[derive(Debug, Args)]
pub struct HeaderArgs {
    /// Sender address (0..=254).
    #[arg(long, default_value_t = 0)]
    pub src: u8,
    /// Receiver address (255 = broadcast).
    #[arg(long, default_value_t = 255)]
    pub dst: u8,
    /// Sequence number.
    #[arg(long, default_value_t = 0)]
    pub seq: u8,
    /// Header flags (0..=15; 1 = response).
    #[arg(long, default_value_t = 0)]
    pub flags: u8,
}

/// Arguments of `shoal link encode`.
#[derive(Debug, Args)]
pub struct EncodeArgs {
    /// The message.
    #[command(subcommand)]
    pub message: EncodeMessage,
}

/// Messages `shoal link encode` can build (SI units).
#[derive(Debug, Subcommand)]
pub enum EncodeMessage {
    /// HEARTBEAT.
    Heartbeat {
        /// Mode: idle, swim, safe, host.
        #[arg(long, default_value = "host")]
        mode: String,
        /// Status bits.
        #[arg(long, default_value_t = 0)]
        status: u8,
        /// Battery voltage (V).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        battery: f64,
        /// Receive errors.
        #[arg(long, default_value_t = 0)]
        rx_errors: u8,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// ACK.
    Ack {
        /// Acknowledged message id.
        #[arg(long)]
        msg_id: u8,
        /// Acknowledged sequence number.
        #[arg(long)]
        ack_seq: u8,
        /// Result: accepted, rejected, unsupported, busy.
        #[arg(long, default_value = "accepted")]
        result: String,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// TIMESYNC (request, or response with --flags 1).
    Timesync {
        /// Requester clock (ms).
        #[arg(long)]
        t1: u32,
        /// Responder clock (ms).
        #[arg(long, default_value_t = 0)]
        t2: u32,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// SET_GAIT: frequency ν (Hz) and offset X (rad).
    SetGait {
        /// Frequency ν (Hz).
        #[arg(long, allow_negative_numbers = true)]
        freq: f64,
        /// Direction offset X (rad, > 0 turns right).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        offset: f64,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// SET_CPG: ν, R1..R3, φ12, φ13, X1..X3.
    SetCpg {
        /// Frequency ν (Hz).
        #[arg(long, allow_negative_numbers = true)]
        freq: f64,
        /// Amplitudes R1,R2,R3 (rad).
        #[arg(
            long,
            value_delimiter = ',',
            num_args = 1..=3,
            allow_negative_numbers = true
        )]
        r: Vec<f64>,
        /// Phase biases φ12,φ13 (rad).
        #[arg(
            long,
            value_delimiter = ',',
            num_args = 1..=2,
            allow_negative_numbers = true
        )]
        bias: Vec<f64>,
        /// Offsets X1,X2,X3 (rad).
        #[arg(long, value_delimiter = ',', num_args = 1..=3, default_values_t = [0.0, 0.0, 0.0], allow_negative_numbers = true)]
        x: Vec<f64>,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// PHASE broadcast.
    Phase {
        /// Phase φ (rad, reduced mod 2π).
        #[arg(long, allow_negative_numbers = true)]
        phase: f64,
        /// Frequency ν (Hz, 0.02 Hz steps).
        #[arg(long, allow_negative_numbers = true)]
        freq: f64,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// FEEDBACK.
    Feedback {
        /// Robot clock (ms).
        #[arg(long, default_value_t = 0)]
        t_ms: u32,
        /// Phase φ1 (rad).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        phase: f64,
        /// Measured frequency (Hz).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        freq: f64,
        /// Offset state x1 (rad).
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        offset: f64,
        /// Joint angles θ1,θ2,θ3 (rad).
        #[arg(long, value_delimiter = ',', num_args = 1..=3, default_values_t = [0.0, 0.0, 0.0], allow_negative_numbers = true)]
        theta: Vec<f64>,
        /// Mode: idle, swim, safe, host.
        #[arg(long, default_value = "swim")]
        mode: String,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// STOP.
    Stop {
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// SET_HEADING: the fish's on-board heading hold (`hold`) or its end
    /// (`off`).
    SetHeading {
        /// Hold a heading, or switch the hold off.
        #[command(subcommand)]
        hold: HeadingHold,
    },
}

/// The two forms of SET_HEADING (docs/link-protocol.md, docs/fish.md).
#[derive(Debug, Subcommand)]
pub enum HeadingHold {
    /// Hold heading `--target` with gain `--gain`, the steering offset
    /// saturated at `--limit`.
    Hold {
        /// Target heading (rad, counter-clockwise from the sensor's zero;
        /// reduced to [-pi, pi)).
        #[arg(long, allow_negative_numbers = true)]
        target: f64,
        /// Gain k (rad of offset per rad of heading error; the fish accepts
        /// (0, 50]).
        #[arg(long, allow_negative_numbers = true)]
        gain: f64,
        /// Saturation of the steering offset |X| (rad; the fish accepts
        /// (0, 1]).
        #[arg(long, allow_negative_numbers = true)]
        limit: f64,
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
    /// Switch the hold off (the last SET_GAIT's offset is in force again).
    Off {
        /// The frame header (addresses, sequence, flags, epoch).
        #[command(flatten)]
        header: HeaderArgs,
    },
}

/// Arguments of `shoal link decode`.
#[derive(Debug, Args)]
pub struct DecodeArgs {
    /// Wire bytes as hex (spaces, ':' and '-' allowed; delimiters optional).
    pub hex: String,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Decode a stream of frames (drops are reported, not fatal).
    #[arg(long)]
    pub stream: bool,
}

/// Arguments of `shoal link budget`.
#[derive(Debug, Args)]
pub struct BudgetArgs {
    /// Baud rate (bit/s).
    #[arg(long, default_value_t = 9600)]
    pub baud: u32,
    /// Number of fish sharing the channel.
    #[arg(long, default_value_t = 14)]
    pub fish: u32,
    /// Usable fraction of the channel, in (0, 1].
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub utilization: f64,
    /// Heartbeat rate per node (Hz).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub heartbeat_hz: f64,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `shoal link monitor`.
#[derive(Debug, Args)]
pub struct MonitorArgs {
    /// Serial device.
    #[arg(long)]
    pub port: String,
    /// Baud rate.
    #[arg(long, default_value_t = 115_200)]
    pub baud: u32,
    /// Stop after this many seconds (default: run until SIGINT or SIGTERM).
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Print JSON lines.
    #[arg(long)]
    pub json: bool,
    /// Also record the traffic to this MCAP file (finished on SIGINT and
    /// SIGTERM; flushed twice a second, so a hard kill loses less than the
    /// last second).
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "log",
        value_name = "FILE"
    )]
    pub log: Option<String>,
}

/// Arguments of `shoal link simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// Number of robots.
    #[arg(long, default_value_t = 3)]
    pub fish: usize,
    /// Simulated seconds.
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true)]
    pub duration: f64,
    /// Baud rate.
    #[arg(long, default_value_t = 9600)]
    pub baud: u32,
    /// Probability that a write is lost per receiver.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub loss: f64,
    /// Bit error rate.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub ber: f64,
    /// Radio latency (ms).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub latency_ms: f64,
    /// The host goes silent at this time (s).
    #[arg(long, allow_negative_numbers = true)]
    pub host_silent_after: Option<f64>,
    /// Seed of the radio.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Record to this MCAP file.
    #[arg(
        short = 'o',
        long = "output",
        visible_alias = "log",
        value_name = "FILE"
    )]
    pub log: Option<String>,
}

/// A value given on the command line that the link rejects (a field out
/// of range, a frame that does not decode): a usage error (exit 2).
fn core(e: shoal_link::Error) -> CliError {
    CliError::Usage(e.to_string())
}

fn sim_error(e: SimulateError) -> CliError {
    match e {
        SimulateError::Parameter(m) => CliError::Usage(m),
        SimulateError::Link(
            e @ (shoal_link::Error::NotFinite { .. }
            | shoal_link::Error::OutOfRange { .. }
            | shoal_link::Error::FieldRange { .. }
            | shoal_link::Error::Parameter(_)),
        ) => CliError::Usage(e.to_string()),
        SimulateError::Link(e) => e.into(),
        // A fish's configuration comes from the options.
        SimulateError::Fish(e) => CliError::Usage(format!("fish: {e}")),
        #[allow(unreachable_patterns)]
        e => CliError::Core(e.to_string()),
    }
}

fn mode(name: &str) -> CliResult<Mode> {
    Ok(match name {
        "idle" => Mode::Idle,
        "swim" => Mode::Swim,
        "safe" => Mode::Safe,
        "host" => Mode::Host,
        _ => {
            return Err(CliError::Usage(format!(
                "--mode {name:?}: one of idle, swim, safe, host"
            )));
        }
    })
}

fn header(h: &HeaderArgs) -> Header {
    Header {
        flags: h.flags,
        epoch: 0,
        seq: h.seq,
        src: h.src,
        dst: h.dst,
    }
}

fn build(m: &EncodeMessage) -> CliResult<Packet> {
    let (h, message) = match m {
        EncodeMessage::Heartbeat {
            mode: md,
            status,
            battery,
            rx_errors,
            header: h,
        } => (
            h,
            Message::Heartbeat(Heartbeat {
                mode: mode(md)?,
                status: *status,
                battery: Voltage::from_si_named(*battery, "--battery").map_err(core)?,
                rx_errors: *rx_errors,
            }),
        ),
        EncodeMessage::Ack {
            msg_id,
            ack_seq,
            result,
            header: h,
        } => {
            let result = match result.as_str() {
                "accepted" => AckResult::Accepted,
                "rejected" => AckResult::Rejected,
                "unsupported" => AckResult::Unsupported,
                "busy" => AckResult::Busy,
                _ => {
                    return Err(CliError::Usage(format!(
                        "--result {result:?}: one of accepted, rejected, unsupported, busy"
                    )));
                }
            };
            (
                h,
                Message::Ack(Ack {
                    msg_id: *msg_id,
                    seq: *ack_seq,
                    result,
                }),
            )
        }
        EncodeMessage::Timesync { t1, t2, header: h } => (
            h,
            Message::TimeSync(TimeSync {
                t1_ms: *t1,
                t2_ms: *t2,
            }),
        ),
        EncodeMessage::SetGait {
            freq,
            offset,
            header: h,
        } => (
            h,
            Message::SetGait(SetGait::new(*freq, *offset).map_err(core)?),
        ),
        EncodeMessage::SetCpg {
            freq,
            r,
            bias,
            x,
            header: h,
        } => {
            let arr3 = |v: &Vec<f64>, what: &str| -> CliResult<[f64; 3]> {
                v.as_slice()
                    .try_into()
                    .map_err(|_| CliError::Usage(format!("{what} needs 3 comma-separated values")))
            };
            let b: [f64; 2] = bias
                .as_slice()
                .try_into()
                .map_err(|_| CliError::Usage("--bias needs 2 comma-separated values".into()))?;
            (
                h,
                Message::SetCpg(
                    SetCpg::new(*freq, arr3(r, "--r")?, b, arr3(x, "--x")?).map_err(core)?,
                ),
            )
        }
        EncodeMessage::Phase {
            phase,
            freq,
            header: h,
        } => (h, Message::Phase(Phase::new(*phase, *freq).map_err(core)?)),
        EncodeMessage::Feedback {
            t_ms,
            phase,
            freq,
            offset,
            theta,
            mode: md,
            header: h,
        } => {
            let th: [f64; 3] = theta
                .as_slice()
                .try_into()
                .map_err(|_| CliError::Usage("--theta needs 3 comma-separated values".into()))?;
            let a = |v: f64, n: &'static str| Angle::from_si_named(v, n).map_err(core);
            (
                h,
                Message::Feedback(Feedback {
                    t_ms: *t_ms,
                    phase: Phase16::from_si(*phase).map_err(core)?,
                    nu: Freq::from_si_named(*freq, "--freq").map_err(core)?,
                    x: a(*offset, "--offset")?,
                    theta: [
                        a(th[0], "--theta")?,
                        a(th[1], "--theta")?,
                        a(th[2], "--theta")?,
                    ],
                    mode: mode(md)?,
                }),
            )
        }
        EncodeMessage::Stop { header: h } => (h, Message::Stop),
        EncodeMessage::SetHeading {
            hold:
                HeadingHold::Hold {
                    target,
                    gain,
                    limit,
                    header: h,
                },
        } => (
            h,
            Message::SetHeading(SetHeading::new(*target, *gain, *limit).map_err(core)?),
        ),
        EncodeMessage::SetHeading {
            hold: HeadingHold::Off { header: h },
        } => (h, Message::SetHeading(SetHeading::off())),
    };
    Ok(Packet {
        header: header(h),
        message,
    })
}

/// One-line text form of a packet.
pub fn describe(p: &Packet) -> String {
    let v = packet_to_json(p);
    let mut fields = String::new();
    if let Some(m) = v["message"].as_object() {
        for (k, val) in m {
            if k != "type" {
                fields.push_str(&format!(" {k}={val}"));
            }
        }
    }
    format!(
        "{} seq={} src={} dst={} flags={} epoch={}{}",
        SPECS[p.message.id() as usize].name,
        p.header.seq,
        p.header.src,
        p.header.dst,
        p.header.flags,
        p.header.epoch,
        fields
    )
}

fn encode(a: EncodeArgs) -> CliResult {
    let p = build(&a.message)?;
    let mut buf = [0u8; MAX_WIRE];
    let n = p.encode(&mut buf).map_err(core)?;
    println!("{}", to_hex(&buf[..n]));
    Ok(())
}

fn decode(a: DecodeArgs) -> CliResult {
    let bytes = from_hex(&a.hex).map_err(core)?;
    if !a.stream {
        let p = Packet::decode_wire(&bytes)
            .map_err(|e| CliError::Usage(format!("cannot decode frame: {e}")))?;
        if a.json {
            println!("{}", packet_to_json(&p));
        } else {
            println!("{}", describe(&p));
        }
        return Ok(());
    }
    let mut d = Decoder::new();
    for r in d.feed(&bytes) {
        match (r, a.json) {
            (Ok(p), true) => println!("{}", packet_to_json(&p)),
            (Ok(p), false) => println!("{}", describe(&p)),
            (Err(e), true) => println!("{}", json!({"error": e.to_string()})),
            (Err(e), false) => println!("dropped: {e}"),
        }
    }
    // Bytes after the last delimiter are an incomplete frame: reported, not
    // silently lost.
    let incomplete = d.pending() > 0 || d.pending_too_long();
    if incomplete {
        let n = if d.pending_too_long() {
            format!("more than {}", d.pending())
        } else {
            d.pending().to_string()
        };
        let unit = if d.pending() == 1 && !d.pending_too_long() {
            "byte"
        } else {
            "bytes"
        };
        let msg = format!("incomplete frame: {n} trailing {unit} without a 0x00 delimiter");
        if a.json {
            println!(
                "{}",
                json!({"error": msg, "incomplete_frame": true, "trailing_bytes": d.pending()})
            );
        } else {
            println!("dropped: {msg}");
        }
    }
    let s = d.stats();
    eprintln!(
        "{} frames, {} dropped{}",
        s.frames,
        s.errors(),
        if incomplete { ", 1 incomplete" } else { "" }
    );
    Ok(())
}

fn budget(a: BudgetArgs) -> CliResult {
    let mut c = BudgetConfig::new(a.baud, a.fish);
    c.utilization = a.utilization;
    c.heartbeat_hz = a.heartbeat_hz;
    let b = shoal_link::budget(&c).map_err(core)?;
    if a.json {
        println!(
            "{}",
            json!({
                "schema_version": super::SCHEMA_VERSION,
                "baud": a.baud, "fish": a.fish, "bytes_per_s": b.bytes_per_s,
                "phase_frame_bytes": b.phase_frame_bytes,
                "heartbeat_bytes_per_s": b.heartbeat_bytes_per_s,
                "max_phase_hz_per_fish": b.max_phase_hz,
                "max_phase_hz_per_fish_no_heartbeat": b.max_phase_hz_no_heartbeat,
            })
        );
        return Ok(());
    }
    println!(
        "{} baud 8N1 = {:.0} B/s shared by {} fish (+1 host); PHASE frame = {} bytes on the wire",
        a.baud, b.bytes_per_s, a.fish, b.phase_frame_bytes
    );
    println!(
        "heartbeats ({} Hz, {} bytes each): {:.0} B/s; left for phases: {:.0} B/s",
        a.heartbeat_hz, b.heartbeat_frame_bytes, b.heartbeat_bytes_per_s, b.phase_bytes_per_s
    );
    println!(
        "max phase-broadcast rate per fish: {:.2} Hz",
        b.max_phase_hz
    );
    println!(
        "(without heartbeats: {:.2} Hz; at utilization {})",
        b.max_phase_hz_no_heartbeat, a.utilization
    );
    Ok(())
}

/// How often `monitor --log` ends its open chunk and flushes the file, so
/// that a hard kill loses at most this much traffic (less than a second).
const MONITOR_FLUSH_EVERY: Duration = Duration::from_millis(500);

fn monitor(a: MonitorArgs) -> CliResult {
    if let Some(d) = a.duration
        && !(d.is_finite() && d > 0.0)
    {
        return Err(CliError::Usage(format!(
            "--duration {d} must be a positive number of seconds"
        )));
    }
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register_conditional_shutdown(sig, 130, Arc::clone(&stop))
            .and_then(|_| signal_hook::flag::register(sig, Arc::clone(&stop)))
            .map_err(|e| CliError::Core(format!("cannot handle signal {sig}: {e}")))?;
    }
    // The port first: a run that cannot start leaves no log behind.
    let mut port = SerialTransport::open(&a.port, a.baud, Duration::from_millis(100))
        .map_err(|e| CliError::Core(format!("{}: {e}", a.port)))?;
    let mut log = match &a.log {
        Some(p) => {
            Some(McapLogger::create_streaming(p).map_err(|e| CliError::Core(format!("{p}: {e}")))?)
        }
        None => None,
    };
    let start = Instant::now();
    let mut d = Decoder::new();
    let r = monitor_loop(&a, &mut port, log.as_mut(), &mut d, start, &stop);
    if let (Some(l), Some(p)) = (log, &a.log) {
        // Summary and footer, whatever ended the loop (duration, signal,
        // error); a run that failed before logging anything leaves no file.
        let empty = l.message_count() == 0;
        let finished = l.finish().map_err(|e| CliError::Core(format!("{p}: {e}")));
        if r.is_err() && empty {
            let _ = std::fs::remove_file(p);
        }
        r?;
        finished?;
    } else {
        r?;
    }
    let s = d.stats();
    eprintln!("{} frames, {} dropped", s.frames, s.errors());
    Ok(())
}

/// The read loop of `monitor`, until `--duration` or a signal.
fn monitor_loop(
    a: &MonitorArgs,
    port: &mut SerialTransport,
    mut log: Option<&mut McapLogger<std::io::BufWriter<std::fs::File>>>,
    d: &mut Decoder,
    start: Instant,
    stop: &AtomicBool,
) -> CliResult {
    let mut buf = [0u8; 512];
    let mut flushed = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        if a.duration
            .is_some_and(|s| start.elapsed().as_secs_f64() >= s)
        {
            break;
        }
        let n = match port.read(&mut buf, Duration::from_millis(100)) {
            Ok(n) => n,
            Err(e) => return Err(CliError::Core(format!("{}: {e}", a.port))),
        };
        let t = start.elapsed();
        for r in d.feed(&buf[..n]) {
            match r {
                Ok(p) => {
                    if let Some(l) = log.as_deref_mut() {
                        l.log_packet("/link/rx", t.as_nanos() as u64, &p)
                            .map_err(core)?;
                    }
                    if a.json {
                        let mut v = packet_to_json(&p);
                        v["t_s"] = json!(t.as_secs_f64());
                        println!("{v}");
                    } else {
                        println!("{:10.3} {}", t.as_secs_f64(), describe(&p));
                    }
                }
                Err(e) => {
                    if a.json {
                        println!(
                            "{}",
                            json!({"t_s": t.as_secs_f64(), "error": e.to_string()})
                        );
                    } else {
                        println!("{:10.3} dropped: {e}", t.as_secs_f64());
                    }
                }
            }
        }
        // Also when no traffic came: the read timed out after 100 ms.
        if let Some(l) = log.as_deref_mut()
            && flushed.elapsed() >= MONITOR_FLUSH_EVERY
        {
            l.flush().map_err(core)?;
            flushed = Instant::now();
        }
    }
    Ok(())
}

fn simulate(a: SimulateArgs) -> CliResult {
    let mut c = SimLinkConfig::new(a.fish, a.duration, a.seed);
    c.radio.baud = a.baud;
    c.radio.loss = a.loss;
    c.radio.bit_error_rate = a.ber;
    if !(a.latency_ms.is_finite() && (0.0..=60_000.0).contains(&a.latency_ms)) {
        return Err(CliError::Usage(format!(
            "--latency-ms {} is outside [0, 60000]",
            a.latency_ms
        )));
    }
    if let Some(t) = a.host_silent_after
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(CliError::Usage(format!(
            "--host-silent-after {t} must be a time >= 0 s"
        )));
    }
    c.radio.latency_ns = (a.latency_ms * 1e6) as u64;
    c.schedule = vec![
        GaitStep {
            t_s: 0.5,
            nu: 1.0,
            x: 0.0,
        },
        GaitStep {
            t_s: 0.5 * a.duration,
            nu: 2.0,
            x: 0.3,
        },
    ];
    c.host_silent_after_s = a.host_silent_after;
    let r = match &a.log {
        Some(p) => {
            // Validate before the log exists: the radio's settings (--loss,
            // --ber, --baud) are checked here; what simulate_link checks
            // itself (--fish, --duration) fails before it logs, and a failed
            // run removes the log, so no run that fails leaves a file.
            shoal_link::radio::SimRadio::new(a.fish.max(1) + 1, c.radio.clone())
                .map_err(|e| sim_error(SimulateError::Link(e)))?;
            let mut l = McapLogger::create(p).map_err(|e| CliError::Core(format!("{p}: {e}")))?;
            let r = simulate_link(&c, Some(&mut l))
                .map_err(sim_error)
                .and_then(|r| l.finish().map_err(core).map(|_| r));
            if r.is_err() {
                let _ = std::fs::remove_file(p);
            }
            r?
        }
        None => simulate_link::<std::io::Cursor<Vec<u8>>>(&c, None).map_err(sim_error)?,
    };
    println!(
        "{}",
        json!({
            "schema_version": super::SCHEMA_VERSION,
            "acked": r.acked, "failed": r.failed, "tries": r.tries,
            "feedback": r.feedback, "phases": r.phases, "gaps": r.gaps,
            "host_decoder_errors": r.host_decoder.errors(),
            "radio": {"writes": r.radio.writes, "lost": r.radio.lost, "bits_flipped": r.radio.bits_flipped},
            "robots": r.robots.iter().map(|f| json!({"mode": f.status.mode.name(), "nu": f.status.nu, "cmd_nu": f.status.cmd_nu})).collect::<Vec<_>>(),
        })
    );
    Ok(())
}

/// Runs `shoal link`.
pub fn run(args: LinkArgs) -> CliResult {
    match args.command {
        LinkCommand::Encode(a) => encode(a),
        LinkCommand::Decode(a) => decode(a),
        LinkCommand::Budget(a) => budget(a),
        LinkCommand::Monitor(a) => monitor(a),
        LinkCommand::Simulate(a) => simulate(a),
    }
}
