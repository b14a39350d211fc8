//! The radio: the loop's commands out to the fish, their acknowledgements,
//! heartbeats and FEEDBACK back ([`Radio`]).
//!
//! [`LinkRadio`] runs shoal-link's host side (a [`Session`] and a
//! [`Decoder`] per port) over any [`Transport`]: one serial port shared by
//! addressed fish (the thesis's single radio, [`LinkRadio::shared`]) or one
//! port per fish ([`LinkRadio::per_fish`]). On every port it
//!
//! - **deduplicates**: a command equal, in the protocol's units (1 mHz,
//!   1e-4 rad), to the last one sent to that fish is not sent again (it is
//!   sent again once the fish failed to acknowledge it, lost its link or
//!   restarted);
//! - **rate-limits** commands to a byte budget ([`RadioConfig::command_budget`]):
//!   the channel's capacity from `shoal_link::budget` (8N1: baud / 10 bytes
//!   per second, times the utilization) less the heartbeats of every node
//!   and the fish's own FEEDBACK and PHASE traffic. A token bucket of
//!   [`RadioConfig::burst`] seconds of budget admits a command when it holds
//!   the command's wire bytes plus its ACK's; every byte put on the air
//!   except heartbeats (retries included) is charged. A command that does
//!   not fit waits (the newest command per fish wins) and goes out, fish
//!   by fish in turn, as soon as the budget allows;
//! - keeps per-fish link state ([`FishLinkState`]): link up/down, acks
//!   accepted and rejected, commands that failed after the session's
//!   retries, frames lost, the fish's mode from its HEARTBEAT and FEEDBACK
//!   (safe = the fish lost its host).
//!
//! [`Radio::stop_all`] sends STOP to every fish at once, outside the budget
//! and the deduplication, and waits for each fish's ACK; the session retries
//! (4 tries, 300 ms apart by default) and a STOP that exhausted its tries is
//! sent again (a new sequence number) until the time-out.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::time::{Duration, Instant};

use schemars::JsonSchema;
use serde::Serialize;
use shoal_link::budget::{BudgetConfig, budget};
use shoal_link::fixed::Voltage;
use shoal_link::session::{Event as SessionEvent, Session, SessionConfig};
use shoal_link::transport::{SerialTransport, Transport};
use shoal_link::{
    Ack, AckResult, BROADCAST, Decoder, Feedback, MAX_WIRE, Message, Mode, Packet, Phase, SetGait,
};

use crate::rt::ControlIoError;
use crate::types::{Addressed, Command, FishLink, Telemetry};

/// The loop's radio: commands out, link state in.
pub trait Radio: Send {
    /// The fish this radio serves (link addresses), in order.
    fn fish(&self) -> &[u8];

    /// Hands over one cycle's commands (at most one per fish). The radio
    /// may send them now, later (rate limit) or not at all (equal to what
    /// the fish already has); it never blocks for acknowledgements.
    fn send(&mut self, commands: &[Addressed]) -> Result<SendReport, ControlIoError>;

    /// Services the link: reads what arrived (waiting at most `timeout`),
    /// processes acknowledgements, heartbeats and FEEDBACK, sends due
    /// heartbeats, retries and waiting commands.
    fn poll(&mut self, timeout: Duration) -> Result<(), ControlIoError>;

    /// What the controller may know of the link, one entry per fish.
    fn telemetry(&self) -> Telemetry;

    /// Sends STOP to every fish and waits up to `timeout` for every
    /// acknowledgement (retried). Not an error when some fish stay silent:
    /// the report says which.
    fn stop_all(&mut self, timeout: Duration) -> Result<StopReport, ControlIoError>;

    /// Link events since the last call (drained).
    fn take_events(&mut self) -> Vec<LinkEvent>;

    /// The detailed link state of every fish.
    fn link_states(&self) -> Vec<FishLinkState>;
}

impl<R: Radio + ?Sized> Radio for Box<R> {
    fn fish(&self) -> &[u8] {
        (**self).fish()
    }
    fn send(&mut self, commands: &[Addressed]) -> Result<SendReport, ControlIoError> {
        (**self).send(commands)
    }
    fn poll(&mut self, timeout: Duration) -> Result<(), ControlIoError> {
        (**self).poll(timeout)
    }
    fn telemetry(&self) -> Telemetry {
        (**self).telemetry()
    }
    fn stop_all(&mut self, timeout: Duration) -> Result<StopReport, ControlIoError> {
        (**self).stop_all(timeout)
    }
    fn take_events(&mut self) -> Vec<LinkEvent> {
        (**self).take_events()
    }
    fn link_states(&self) -> Vec<FishLinkState> {
        (**self).link_states()
    }
}

/// What [`Radio::send`] did with one cycle's commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, JsonSchema)]
pub struct SendReport {
    /// Commands put on the air now (including waiting ones of earlier
    /// cycles that now fit the budget).
    pub sent: u32,
    /// Commands equal to what the fish already has (not sent).
    pub deduplicated: u32,
    /// Commands waiting for the budget after this call.
    pub waiting: u32,
    /// Commands that could not be encoded (NaN, outside the codec's range)
    /// or were addressed to a fish this radio does not serve.
    pub invalid: u32,
}

/// What [`Radio::stop_all`] achieved.
#[derive(Debug, Clone, PartialEq, Default, Serialize, JsonSchema)]
pub struct StopReport {
    /// Fish that acknowledged STOP.
    pub acknowledged: Vec<u8>,
    /// Fish that did not within the time-out.
    pub unacknowledged: Vec<u8>,
    /// STOP frames transmitted (first tries, the session's retries and
    /// re-sends).
    pub frames: u32,
    /// Time spent (ms).
    pub elapsed_ms: f64,
}

impl StopReport {
    /// Whether every fish acknowledged.
    pub fn all_acknowledged(&self) -> bool {
        self.unacknowledged.is_empty()
    }
}

/// Something that happened on the link.
#[derive(Debug, Clone, PartialEq, Serialize, JsonSchema)]
#[serde(tag = "event", rename_all = "snake_case")]
pub enum LinkEvent {
    /// The fish is heard (first frame, or again after a loss).
    LinkUp {
        /// Fish address.
        fish: u8,
    },
    /// Nothing heard from the fish for the link time-out.
    LinkLost {
        /// Fish address.
        fish: u8,
    },
    /// A command was acknowledged.
    Acked {
        /// Fish address.
        fish: u8,
        /// The command (`"set_gait"`, `"stop"`).
        command: &'static str,
        /// The fish's answer (`"accepted"`, `"rejected"`, ...).
        result: &'static str,
        /// Transmissions it took.
        tries: u32,
    },
    /// A command went unacknowledged after all its tries.
    CommandFailed {
        /// Fish address.
        fish: u8,
        /// The command.
        command: &'static str,
        /// Transmissions.
        tries: u32,
    },
    /// The fish rebooted (a new session epoch).
    PeerRestarted {
        /// Fish address.
        fish: u8,
        /// Its new epoch.
        epoch: u8,
    },
    /// The fish's mode (from HEARTBEAT or FEEDBACK) changed; `"safe"` means
    /// it lost its host.
    ModeChanged {
        /// Fish address.
        fish: u8,
        /// The new mode (`"idle"`, `"swim"`, `"safe"`).
        mode: &'static str,
    },
    /// A command could not be sent at all.
    Invalid {
        /// Fish address.
        fish: u8,
        /// Why.
        reason: String,
    },
}

/// The last FEEDBACK of a fish, in SI units.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, JsonSchema)]
pub struct FeedbackState {
    /// The fish's clock (ms).
    pub t_ms: u32,
    /// First-joint phase (rad).
    pub phase: f64,
    /// Measured frequency (Hz).
    pub nu: f64,
    /// Offset state x_1 (rad).
    pub x: f64,
    /// Joint angles (rad).
    pub theta: [f64; 3],
}

/// Everything the radio knows about one fish.
#[derive(Debug, Clone, PartialEq, Default, Serialize, JsonSchema)]
pub struct FishLinkState {
    /// Fish address.
    pub fish: u8,
    /// Index of its port.
    pub port: usize,
    /// Whether the fish is heard.
    pub link_up: bool,
    /// Whether its last HEARTBEAT or FEEDBACK said safe (host lost).
    pub safe: bool,
    /// Its last reported mode.
    pub mode: Option<&'static str>,
    /// Whether the last acknowledged command was accepted.
    pub last_command_accepted: Option<bool>,
    /// The command last put on the air (`"set_gait 1.500 Hz -0.3000 rad"`,
    /// `"stop"`).
    pub last_sent: Option<String>,
    /// Commands put on the air (first transmissions).
    pub commands_sent: u64,
    /// Commands acknowledged as accepted.
    pub acks_accepted: u64,
    /// Commands acknowledged otherwise (rejected, unsupported, busy).
    pub acks_rejected: u64,
    /// Retransmissions of acknowledged or failed commands.
    pub retries: u64,
    /// Commands that got no ACK after every try.
    pub command_failures: u64,
    /// Commands not sent because the fish already had them.
    pub deduplicated: u64,
    /// Commands that had to wait for the budget.
    pub deferred: u64,
    /// Waiting commands replaced by a newer one before they went out.
    pub replaced: u64,
    /// Frames received from the fish.
    pub frames_received: u64,
    /// Frames from the fish lost on the way (sequence gaps).
    pub frames_lost: u64,
    /// Times the fish restarted.
    pub restarts: u64,
    /// The last FEEDBACK.
    pub feedback: Option<FeedbackState>,
}

/// Settings of a [`LinkRadio`].
#[derive(Debug, Clone, PartialEq)]
pub struct RadioConfig {
    /// Baud rate of every port (8N1), > 0.
    pub baud: u32,
    /// Fraction of the channel the budget may plan with, in (0, 1]; the
    /// rest absorbs collisions and timing slack. Default 0.8.
    pub utilization: f64,
    /// FEEDBACK rate of each fish (Hz, shoal-fish's default 10), reserved.
    pub fish_feedback_hz: f64,
    /// PHASE broadcast rate of each fish (Hz, default 4), reserved.
    pub fish_phase_hz: f64,
    /// Depth of the token bucket: this much time of command budget may go
    /// out in one burst (default 200 ms).
    pub burst: Duration,
    /// The host's session: address, timers, retries, epoch. The default is
    /// host 0 with a random epoch ([`SessionConfig::with_random_epoch`]).
    pub session: SessionConfig,
    /// Relay every PHASE frame a fish sends to the ports of the other fish
    /// (fish on their own radios do not hear each other; the formation's
    /// `phase_link = "relayed"`). Default off. The relayed bytes are
    /// reserved in each port's budget (`fish_phase_hz` for every fish on
    /// the other ports).
    pub relay_phase: bool,
}

impl RadioConfig {
    /// Defaults at `baud`.
    pub fn new(baud: u32) -> Self {
        RadioConfig {
            baud,
            utilization: 0.8,
            fish_feedback_hz: 10.0,
            fish_phase_hz: 4.0,
            burst: Duration::from_millis(200),
            session: SessionConfig::new(0, Mode::Host).with_random_epoch(),
            relay_phase: false,
        }
    }

    /// The command budget of one port shared by `fish` fish.
    pub fn command_budget(&self, fish: usize) -> Result<CommandBudget, ControlIoError> {
        let n = u32::try_from(fish).unwrap_or(u32::MAX);
        let rate = |name: &'static str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(v)
            } else {
                Err(ControlIoError::config(
                    name,
                    format!("must be finite and >= 0, not {v}"),
                ))
            }
        };
        let fb = rate("fish_feedback_hz", self.fish_feedback_hz)?;
        let ph = rate("fish_phase_hz", self.fish_phase_hz)?;
        self.session.validate()?;
        let b = budget(&BudgetConfig {
            baud: self.baud,
            fish: n,
            bits_per_byte: 10,
            utilization: self.utilization,
            heartbeat_hz: 1000.0 / self.session.heartbeat_ms as f64,
            hosts: 1,
        })
        .map_err(|e| ControlIoError::config("radio budget", e.to_string()))?;
        let usable = b.bytes_per_s * self.utilization;
        let fish_traffic = fish as f64
            * (fb * wire_bytes(Message::Feedback(Feedback::default())) as f64
                + ph * wire_bytes(Message::Phase(Phase::default())) as f64);
        let commands = usable - b.heartbeat_bytes_per_s - fish_traffic;
        let per_command = gait_cost() as f64;
        if commands < per_command {
            return Err(ControlIoError::config(
                "radio budget",
                format!(
                    "nothing left for commands at {} baud with {fish} fish on one channel: \
                     {usable:.0} B/s usable, {:.0} B/s heartbeats, {fish_traffic:.0} B/s \
                     FEEDBACK and PHASE (raise the baud rate, lower the fish's rates or \
                     give each fish its own port)",
                    self.baud, b.heartbeat_bytes_per_s
                ),
            ));
        }
        if self.burst.is_zero() {
            return Err(ControlIoError::config("burst", "must be > 0".into()));
        }
        Ok(CommandBudget {
            capacity_bytes_per_s: b.bytes_per_s,
            usable_bytes_per_s: usable,
            heartbeat_bytes_per_s: b.heartbeat_bytes_per_s,
            fish_bytes_per_s: fish_traffic,
            command_bytes_per_s: commands,
            gait_commands_per_s: commands / per_command,
        })
    }
}

/// The byte budget of one port ([`RadioConfig::command_budget`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct CommandBudget {
    /// baud / 10 (8N1).
    pub capacity_bytes_per_s: f64,
    /// Capacity times the utilization.
    pub usable_bytes_per_s: f64,
    /// Heartbeats of the fish and the host (15 bytes each at 1 Hz).
    pub heartbeat_bytes_per_s: f64,
    /// The fish's FEEDBACK (28 bytes) and PHASE (14 bytes) frames.
    pub fish_bytes_per_s: f64,
    /// What is left for commands and their ACKs.
    pub command_bytes_per_s: f64,
    /// SET_GAIT commands per second that fit (15 bytes + a 14-byte ACK).
    pub gait_commands_per_s: f64,
}

fn wire_bytes(m: Message) -> usize {
    Packet::new(0, 0, 0, m).wire_len()
}

fn ack_bytes() -> usize {
    wire_bytes(Message::Ack(Ack::default()))
}

fn gait_cost() -> usize {
    wire_bytes(Message::SetGait(SetGait::default())) + ack_bytes()
}

/// A command as it goes on the wire: the unit of deduplication.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WireCommand {
    /// SET_GAIT in its fixed-point units.
    Gait(SetGait),
    /// STOP.
    Stop,
}

impl WireCommand {
    /// Quantizes a command (`Gait` with nu = 0 is STOP, as in the
    /// simulator's fleet: the fish refuse SET_GAIT below 0.5 Hz and STOP is
    /// their idle command). NaN, infinite and out-of-range values are
    /// errors.
    pub fn from_command(c: Command) -> Result<Self, shoal_link::Error> {
        match c {
            Command::Stop => Ok(WireCommand::Stop),
            Command::Gait { nu: 0.0, .. } => Ok(WireCommand::Stop),
            Command::Gait { nu, x } => Ok(WireCommand::Gait(SetGait::new(nu, x)?)),
        }
    }

    /// The link message.
    pub fn message(self) -> Message {
        match self {
            WireCommand::Gait(g) => Message::SetGait(g),
            WireCommand::Stop => Message::Stop,
        }
    }

    fn describe(self) -> String {
        match self {
            WireCommand::Gait(g) => format!("set_gait {:.3} Hz {:.4} rad", g.nu.si(), g.x.si()),
            WireCommand::Stop => "stop".into(),
        }
    }
}

fn command_name(msg_id: u8) -> &'static str {
    match msg_id {
        3 => "set_gait",
        4 => "set_cpg",
        7 => "stop",
        _ => "other",
    }
}

/// A token bucket of bytes.
#[derive(Debug, Clone)]
struct Bucket {
    rate: f64,
    depth: f64,
    tokens: f64,
    at: Duration,
}

impl Bucket {
    fn refill(&mut self, now: Duration) {
        let dt = now.saturating_sub(self.at).as_secs_f64();
        self.at = now;
        self.tokens = (self.tokens + dt * self.rate).min(self.depth);
    }
}

/// One transport with its decoder, session and budget.
struct Port {
    transport: Box<dyn Transport>,
    decoder: Decoder,
    session: Session,
    bucket: Bucket,
    budget: CommandBudget,
    bytes_sent: u64,
    frames_sent: u64,
    phase_relayed: u64,
}

#[derive(Debug, Clone, Default)]
struct FishEntry {
    port: usize,
    /// What the fish has (or is being told): the deduplication reference.
    last_sent: Option<WireCommand>,
    /// A command waiting for the budget, and whether it was counted as
    /// deferred.
    waiting: Option<(WireCommand, bool)>,
    mode: Option<Mode>,
    state: FishLinkState,
}

/// Per-port counters of a [`LinkRadio`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PortStats {
    /// The fish on this port.
    pub fish: Vec<u8>,
    /// Its budget.
    pub budget: CommandBudget,
    /// Bytes written (all frames).
    pub bytes_sent: u64,
    /// Frames written (all kinds).
    pub frames_sent: u64,
    /// Frames the decoder dropped (corrupt, truncated ...).
    pub decoder_errors: u32,
    /// PHASE frames of other ports' fish relayed onto this port.
    pub phase_relayed: u64,
}

/// shoal-link's host side as the loop's [`Radio`].
pub struct LinkRadio {
    ports: Vec<Port>,
    fish: Vec<u8>,
    entries: BTreeMap<u8, FishEntry>,
    events: VecDeque<LinkEvent>,
    start: Instant,
    /// Round-robin cursor over `fish` for waiting commands.
    turn: usize,
    /// STOPs of a running `stop_all`: fish -> seq.
    stopping: BTreeMap<u8, u8>,
    stop_acked: BTreeSet<u8>,
    /// STOPs whose tries were exhausted during `stop_all`.
    stop_resend: Vec<u8>,
    stop_frames: u32,
    buf: Vec<u8>,
    relay_phase: bool,
}

impl LinkRadio {
    /// One transport shared by every fish in `fish` (addressed frames on
    /// one radio channel, the thesis's set-up).
    pub fn shared(
        transport: impl Transport + 'static,
        fish: &[u8],
        config: RadioConfig,
    ) -> Result<Self, ControlIoError> {
        Self::with_ports(vec![(Box::new(transport), fish.to_vec())], config)
    }

    /// One transport per fish: `(address, transport)`.
    pub fn per_fish(
        ports: Vec<(u8, Box<dyn Transport>)>,
        config: RadioConfig,
    ) -> Result<Self, ControlIoError> {
        Self::with_ports(
            ports.into_iter().map(|(a, t)| (t, vec![a])).collect(),
            config,
        )
    }

    /// Opens one serial port for every fish.
    pub fn open_shared(
        path: &str,
        fish: &[u8],
        config: RadioConfig,
    ) -> Result<Self, ControlIoError> {
        let t = open_serial(path, config.baud)?;
        Self::shared(t, fish, config)
    }

    /// Opens one serial port per fish: `(address, path)`.
    pub fn open_per_fish(
        ports: &[(u8, String)],
        config: RadioConfig,
    ) -> Result<Self, ControlIoError> {
        let mut v: Vec<(u8, Box<dyn Transport>)> = Vec::with_capacity(ports.len());
        for (a, p) in ports {
            v.push((*a, Box::new(open_serial(p, config.baud)?)));
        }
        Self::per_fish(v, config)
    }

    /// Any grouping of fish on transports: `(transport, fish on it)`.
    pub fn with_ports(
        ports: Vec<(Box<dyn Transport>, Vec<u8>)>,
        config: RadioConfig,
    ) -> Result<Self, ControlIoError> {
        if ports.is_empty() {
            return Err(ControlIoError::config("radio", "no port".into()));
        }
        let mut fish = Vec::new();
        let mut entries = BTreeMap::new();
        let mut built = Vec::with_capacity(ports.len());
        let total: usize = ports.iter().map(|p| p.1.len()).sum();
        for (k, (transport, list)) in ports.into_iter().enumerate() {
            if list.is_empty() {
                return Err(ControlIoError::config(
                    "radio",
                    format!("port {k} has no fish"),
                ));
            }
            for &a in &list {
                if a == BROADCAST || a == config.session.id {
                    return Err(ControlIoError::config(
                        "fish",
                        format!(
                            "{a} is not a fish address (1..=254, not the host's {})",
                            config.session.id
                        ),
                    ));
                }
                if entries.contains_key(&a) {
                    return Err(ControlIoError::config(
                        "fish",
                        format!("fish {a} is listed twice"),
                    ));
                }
                entries.insert(
                    a,
                    FishEntry {
                        port: k,
                        state: FishLinkState {
                            fish: a,
                            port: k,
                            ..Default::default()
                        },
                        ..Default::default()
                    },
                );
                fish.push(a);
            }
            let mut b = config.command_budget(list.len())?;
            if config.relay_phase {
                // The other ports' fish's PHASE frames come down this one.
                let relayed = (total - list.len()) as f64
                    * config.fish_phase_hz
                    * wire_bytes(Message::Phase(Phase::default())) as f64;
                b.fish_bytes_per_s += relayed;
                b.command_bytes_per_s -= relayed;
                b.gait_commands_per_s = b.command_bytes_per_s / gait_cost() as f64;
                if b.command_bytes_per_s < gait_cost() as f64 {
                    return Err(ControlIoError::config(
                        "radio budget",
                        format!(
                            "port {k}: relaying the PHASE frames of {} fish at {} Hz leaves nothing for commands at {} baud",
                            total - list.len(),
                            config.fish_phase_hz,
                            config.baud
                        ),
                    ));
                }
            }
            built.push(Port {
                transport,
                decoder: Decoder::new(),
                session: Session::new(config.session.clone())?,
                bucket: Bucket {
                    rate: b.command_bytes_per_s,
                    depth: (b.command_bytes_per_s * config.burst.as_secs_f64())
                        .max(gait_cost() as f64),
                    tokens: (b.command_bytes_per_s * config.burst.as_secs_f64())
                        .max(gait_cost() as f64),
                    at: Duration::ZERO,
                },
                budget: b,
                bytes_sent: 0,
                frames_sent: 0,
                phase_relayed: 0,
            });
        }
        Ok(LinkRadio {
            ports: built,
            fish,
            entries,
            events: VecDeque::new(),
            start: Instant::now(),
            turn: 0,
            stopping: BTreeMap::new(),
            stop_acked: BTreeSet::new(),
            stop_resend: Vec::new(),
            stop_frames: 0,
            buf: vec![0; 4096],
            relay_phase: config.relay_phase,
        })
    }

    /// Per-port counters and budgets.
    pub fn port_stats(&self) -> Vec<PortStats> {
        self.ports
            .iter()
            .enumerate()
            .map(|(k, p)| PortStats {
                fish: self
                    .fish
                    .iter()
                    .copied()
                    .filter(|a| self.entries.get(a).is_some_and(|e| e.port == k))
                    .collect(),
                budget: p.budget,
                bytes_sent: p.bytes_sent,
                frames_sent: p.frames_sent,
                decoder_errors: p.decoder.stats().errors(),
                phase_relayed: p.phase_relayed,
            })
            .collect()
    }

    /// The session of port `k` (peers, time sync), if it exists.
    pub fn session(&self, k: usize) -> Option<&Session> {
        self.ports.get(k).map(|p| &p.session)
    }

    fn elapsed(&self) -> Duration {
        self.start.elapsed()
    }

    fn now_ms(&self) -> u64 {
        u64::try_from(self.elapsed().as_millis()).unwrap_or(u64::MAX)
    }

    /// Writes everything the port's session has queued, charging the budget.
    fn flush(&mut self, k: usize) -> Result<(), ControlIoError> {
        let Some(port) = self.ports.get_mut(k) else {
            return Ok(());
        };
        let mut wire = [0u8; MAX_WIRE];
        while let Some(p) = port.session.pop_outgoing() {
            let n = p.encode(&mut wire)?;
            port.transport.write_all(wire.get(..n).unwrap_or(&[]))?;
            port.bytes_sent += n as u64;
            port.frames_sent += 1;
            if !matches!(p.message, Message::Heartbeat(_)) {
                let mut cost = n as f64;
                if p.message.is_command() && p.header.dst != BROADCAST {
                    cost += ack_bytes() as f64;
                }
                port.bucket.tokens -= cost;
            }
            if p.message == Message::Stop && self.stopping.contains_key(&p.header.dst) {
                self.stop_frames += 1;
            }
        }
        Ok(())
    }

    /// Puts waiting commands on the air while the budget allows, fish by
    /// fish in turn (the cursor moves past the last fish served, so a
    /// short budget is shared instead of starving the last fish).
    fn dispatch(&mut self, report: &mut SendReport) -> Result<(), ControlIoError> {
        let now = self.elapsed();
        let now_ms = self.now_ms();
        for p in &mut self.ports {
            p.bucket.refill(now);
        }
        let n = self.fish.len();
        let cursor = self.turn;
        for i in 0..n {
            let Some(&a) = self.fish.get((cursor + i) % n) else {
                continue;
            };
            let Some(e) = self.entries.get_mut(&a) else {
                continue;
            };
            let Some((cmd, counted)) = e.waiting else {
                continue;
            };
            let Some(port) = self.ports.get_mut(e.port) else {
                continue;
            };
            let cost = (wire_bytes(cmd.message()) + ack_bytes()) as f64;
            if port.bucket.tokens >= cost {
                port.session.send(a, cmd.message(), now_ms);
                e.waiting = None;
                e.last_sent = Some(cmd);
                e.state.last_sent = Some(cmd.describe());
                e.state.commands_sent += 1;
                report.sent += 1;
                self.turn = (cursor + i + 1) % n;
                // Written (and charged) at once, so the next fish on this
                // port sees the cost.
                let k = e.port;
                self.flush(k)?;
            } else if !counted {
                e.waiting = Some((cmd, true));
                e.state.deferred += 1;
            }
        }
        report.waiting = self
            .entries
            .values()
            .filter(|e| e.waiting.is_some())
            .count() as u32;
        Ok(())
    }

    fn mode_seen(&mut self, fish: u8, mode: Mode) {
        let Some(e) = self.entries.get_mut(&fish) else {
            return;
        };
        if e.mode != Some(mode) {
            e.mode = Some(mode);
            e.state.mode = Some(mode.name());
            e.state.safe = mode == Mode::Safe;
            self.events.push_back(LinkEvent::ModeChanged {
                fish,
                mode: mode.name(),
            });
        }
    }

    fn session_event(&mut self, ev: SessionEvent) {
        match ev {
            SessionEvent::LinkUp { peer } => {
                if self.entries.contains_key(&peer) {
                    self.events.push_back(LinkEvent::LinkUp { fish: peer });
                }
            }
            SessionEvent::LinkLost { peer } => {
                if let Some(e) = self.entries.get_mut(&peer) {
                    // The fish will fall back to its safe state: tell it
                    // again when it is back.
                    e.last_sent = None;
                    self.events.push_back(LinkEvent::LinkLost { fish: peer });
                }
            }
            SessionEvent::Acked {
                peer,
                msg_id,
                seq,
                result,
                tries,
            } => {
                if let Some(e) = self.entries.get_mut(&peer) {
                    let ok = result == AckResult::Accepted;
                    e.state.last_command_accepted = Some(ok);
                    if ok {
                        e.state.acks_accepted += 1;
                    } else {
                        e.state.acks_rejected += 1;
                    }
                    e.state.retries += u64::from(tries.saturating_sub(1));
                    self.events.push_back(LinkEvent::Acked {
                        fish: peer,
                        command: command_name(msg_id),
                        result: result.name(),
                        tries,
                    });
                }
                if msg_id == 7 && self.stopping.get(&peer) == Some(&seq) {
                    self.stopping.remove(&peer);
                    self.stop_acked.insert(peer);
                }
            }
            SessionEvent::CommandFailed {
                peer,
                msg_id,
                seq,
                tries,
            } => {
                if let Some(e) = self.entries.get_mut(&peer) {
                    e.state.command_failures += 1;
                    e.state.retries += u64::from(tries.saturating_sub(1));
                    // Not in force: send it again when asked.
                    e.last_sent = None;
                    self.events.push_back(LinkEvent::CommandFailed {
                        fish: peer,
                        command: command_name(msg_id),
                        tries,
                    });
                }
                if msg_id == 7 && self.stopping.get(&peer) == Some(&seq) {
                    // stop_all sends it again (a new sequence number).
                    self.stop_resend.push(peer);
                }
            }
            SessionEvent::PeerRestarted { peer, epoch } => {
                if let Some(e) = self.entries.get_mut(&peer) {
                    e.last_sent = None;
                    e.mode = None;
                    e.state.restarts += 1;
                    self.events
                        .push_back(LinkEvent::PeerRestarted { fish: peer, epoch });
                }
            }
            SessionEvent::Superseded { .. } | SessionEvent::TimeSync { .. } => {}
        }
    }

    /// Reads port `k` once (at most `timeout`) and processes everything.
    fn service(&mut self, k: usize, timeout: Duration) -> Result<(), ControlIoError> {
        let now_ms = self.now_ms();
        if let Some(p) = self.ports.get_mut(k) {
            p.session.poll(now_ms);
        }
        self.flush(k)?;
        let Some(p) = self.ports.get_mut(k) else {
            return Ok(());
        };
        let n = p.transport.read(&mut self.buf, timeout)?;
        let now_ms = u64::try_from(self.start.elapsed().as_millis()).unwrap_or(u64::MAX);
        let mut app = Vec::new();
        let mut relay = Vec::new();
        for &b in self.buf.get(..n).unwrap_or(&[]) {
            if let Some(Ok(pkt)) = p.decoder.push(b) {
                if self.relay_phase
                    && matches!(pkt.message, Message::Phase(_))
                    && self
                        .entries
                        .get(&pkt.header.src)
                        .is_some_and(|e| e.port == k)
                {
                    relay.push(pkt);
                }
                if let Some(a) = p.session.receive(&pkt, now_ms) {
                    app.push(a);
                }
            }
        }
        self.relay(k, &relay)?;
        let Some(p) = self.ports.get_mut(k) else {
            return Ok(());
        };
        let errors = p.decoder.stats().errors();
        p.session.set_heartbeat_fields(0, Voltage(0), errors);
        p.session.poll(now_ms);
        let mut evs = Vec::new();
        while let Some(e) = p.session.pop_event() {
            evs.push(e);
        }
        for pkt in app {
            let src = pkt.header.src;
            match pkt.message {
                Message::Heartbeat(hb) => self.mode_seen(src, hb.mode),
                Message::Feedback(fb) => {
                    self.mode_seen(src, fb.mode);
                    if let Some(e) = self.entries.get_mut(&src) {
                        e.state.feedback = Some(FeedbackState {
                            t_ms: fb.t_ms,
                            phase: fb.phase.si(),
                            nu: fb.nu.si(),
                            x: fb.x.si(),
                            theta: fb.theta.map(|t| t.si()),
                        });
                    }
                }
                _ => {}
            }
        }
        for e in evs {
            self.session_event(e);
        }
        self.flush(k)
    }

    /// Writes the PHASE frames `pkts` received on port `from` unchanged
    /// (the fish's own header) to every other port, charging their budgets.
    fn relay(&mut self, from: usize, pkts: &[Packet]) -> Result<(), ControlIoError> {
        let mut wire = [0u8; MAX_WIRE];
        for pkt in pkts {
            let n = pkt.encode(&mut wire)?;
            let bytes = wire.get(..n).unwrap_or(&[]);
            for (k, port) in self.ports.iter_mut().enumerate() {
                if k == from {
                    continue;
                }
                port.transport.write_all(bytes)?;
                port.bytes_sent += n as u64;
                port.frames_sent += 1;
                port.phase_relayed += 1;
                port.bucket.tokens -= n as f64;
            }
        }
        Ok(())
    }

    fn service_all(&mut self, timeout: Duration) -> Result<(), ControlIoError> {
        let n = self.ports.len();
        let each = if n == 1 {
            timeout
        } else {
            timeout.min(Duration::from_millis(1))
        };
        let deadline = crate::rt::deadline_after(timeout);
        loop {
            for k in 0..n {
                self.service(k, each)?;
            }
            if n == 1 || Instant::now() >= deadline {
                break;
            }
        }
        let mut r = SendReport::default();
        self.dispatch(&mut r)
    }

    /// Queues a STOP to `a` outside the budget and the deduplication and
    /// remembers its sequence number for [`Radio::stop_all`].
    fn queue_stop(&mut self, a: u8) {
        let now_ms = self.now_ms();
        if let Some(e) = self.entries.get_mut(&a)
            && let Some(p) = self.ports.get_mut(e.port)
        {
            e.waiting = None;
            e.last_sent = Some(WireCommand::Stop);
            e.state.last_sent = Some(WireCommand::Stop.describe());
            e.state.commands_sent += 1;
            let seq = p.session.send(a, Message::Stop, now_ms);
            self.stopping.insert(a, seq);
        }
    }
}

fn open_serial(path: &str, baud: u32) -> Result<SerialTransport, ControlIoError> {
    SerialTransport::open(path, baud, Duration::from_millis(10)).map_err(|e| ControlIoError::Open {
        what: "radio port",
        path: path.to_string(),
        message: e.to_string(),
    })
}

impl Radio for LinkRadio {
    fn fish(&self) -> &[u8] {
        &self.fish
    }

    fn send(&mut self, commands: &[Addressed]) -> Result<SendReport, ControlIoError> {
        let mut report = SendReport::default();
        for c in commands {
            let Some(e) = self.entries.get_mut(&c.fish) else {
                report.invalid += 1;
                self.events.push_back(LinkEvent::Invalid {
                    fish: c.fish,
                    reason: "not a fish of this radio".into(),
                });
                continue;
            };
            let w = match WireCommand::from_command(c.command) {
                Ok(w) => w,
                Err(err) => {
                    report.invalid += 1;
                    self.events.push_back(LinkEvent::Invalid {
                        fish: c.fish,
                        reason: err.to_string(),
                    });
                    continue;
                }
            };
            if e.last_sent == Some(w) {
                if e.waiting.take().is_some() {
                    e.state.replaced += 1;
                }
                e.state.deduplicated += 1;
                report.deduplicated += 1;
                continue;
            }
            match e.waiting {
                Some((old, _)) if old == w => {
                    e.state.deduplicated += 1;
                    report.deduplicated += 1;
                }
                Some((_, counted)) => {
                    e.state.replaced += 1;
                    e.waiting = Some((w, counted));
                }
                None => e.waiting = Some((w, false)),
            }
        }
        self.dispatch(&mut report)?;
        Ok(report)
    }

    fn poll(&mut self, timeout: Duration) -> Result<(), ControlIoError> {
        self.service_all(timeout)
    }

    fn telemetry(&self) -> Telemetry {
        Telemetry {
            fish: self
                .fish
                .iter()
                .filter_map(|a| self.entries.get(a))
                .map(|e| FishLink {
                    fish: e.state.fish,
                    link_up: self
                        .ports
                        .get(e.port)
                        .is_some_and(|p| p.session.link_up(e.state.fish)),
                    last_command_accepted: e.state.last_command_accepted,
                    safe: e.state.safe,
                })
                .collect(),
        }
    }

    fn stop_all(&mut self, timeout: Duration) -> Result<StopReport, ControlIoError> {
        let t0 = Instant::now();
        let deadline = crate::rt::deadline_after(timeout);
        self.stopping.clear();
        self.stop_acked.clear();
        self.stop_resend.clear();
        self.stop_frames = 0;
        let fish = self.fish.clone();
        for &a in &fish {
            self.queue_stop(a);
        }
        for k in 0..self.ports.len() {
            self.flush(k)?;
        }
        while !self.stopping.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                break;
            }
            self.service_all(left.min(Duration::from_millis(10)))?;
            for a in std::mem::take(&mut self.stop_resend) {
                self.queue_stop(a);
            }
            for k in 0..self.ports.len() {
                self.flush(k)?;
            }
        }
        let (acknowledged, unacknowledged): (Vec<u8>, Vec<u8>) =
            fish.iter().partition(|&&a| self.stop_acked.contains(&a));
        self.stopping.clear();
        Ok(StopReport {
            acknowledged,
            unacknowledged,
            frames: self.stop_frames,
            elapsed_ms: t0.elapsed().as_secs_f64() * 1e3,
        })
    }

    fn take_events(&mut self) -> Vec<LinkEvent> {
        self.events.drain(..).collect()
    }

    fn link_states(&self) -> Vec<FishLinkState> {
        self.fish
            .iter()
            .filter_map(|a| self.entries.get(a))
            .map(|e| {
                let mut s = e.state.clone();
                if let Some(p) = self.ports.get(e.port) {
                    s.link_up = p.session.link_up(s.fish);
                    if let Some(ps) = p.session.peer(s.fish) {
                        s.frames_received = ps.received;
                        s.frames_lost = ps.gaps;
                    }
                }
                s
            })
            .collect()
    }
}

/// A radio that sends nothing: it deduplicates like [`LinkRadio`] and
/// records what it would have sent, every fish "up" and every STOP
/// acknowledged at once. For dry runs (a replayed log, a controller under
/// development) and tests.
#[derive(Debug, Clone, Default)]
pub struct DryRadio {
    fish: Vec<u8>,
    last: BTreeMap<u8, WireCommand>,
    sent: u64,
    stops: u64,
    events: Vec<LinkEvent>,
}

impl DryRadio {
    /// A dry radio serving `fish`.
    pub fn new(fish: &[u8]) -> Self {
        DryRadio {
            fish: fish.to_vec(),
            ..Default::default()
        }
    }

    /// The last command "sent" to `fish`.
    pub fn last_sent(&self, fish: u8) -> Option<WireCommand> {
        self.last.get(&fish).copied()
    }

    /// Commands "sent" (after deduplication), STOPs of `stop_all` included.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Calls of [`Radio::stop_all`].
    pub fn stop_alls(&self) -> u64 {
        self.stops
    }
}

impl Radio for DryRadio {
    fn fish(&self) -> &[u8] {
        &self.fish
    }

    fn send(&mut self, commands: &[Addressed]) -> Result<SendReport, ControlIoError> {
        let mut r = SendReport::default();
        for c in commands {
            if !self.fish.contains(&c.fish) {
                r.invalid += 1;
                continue;
            }
            match WireCommand::from_command(c.command) {
                Err(e) => {
                    r.invalid += 1;
                    self.events.push(LinkEvent::Invalid {
                        fish: c.fish,
                        reason: e.to_string(),
                    });
                }
                Ok(w) if self.last.get(&c.fish) == Some(&w) => r.deduplicated += 1,
                Ok(w) => {
                    self.last.insert(c.fish, w);
                    self.sent += 1;
                    r.sent += 1;
                }
            }
        }
        Ok(r)
    }

    fn poll(&mut self, _timeout: Duration) -> Result<(), ControlIoError> {
        Ok(())
    }

    fn telemetry(&self) -> Telemetry {
        Telemetry {
            fish: self
                .fish
                .iter()
                .map(|&fish| FishLink {
                    fish,
                    link_up: true,
                    last_command_accepted: self.last.get(&fish).map(|_| true),
                    safe: false,
                })
                .collect(),
        }
    }

    fn stop_all(&mut self, _timeout: Duration) -> Result<StopReport, ControlIoError> {
        self.stops += 1;
        for &a in &self.fish {
            self.last.insert(a, WireCommand::Stop);
            self.sent += 1;
        }
        Ok(StopReport {
            acknowledged: self.fish.clone(),
            unacknowledged: Vec::new(),
            frames: self.fish.len() as u32,
            elapsed_ms: 0.0,
        })
    }

    fn take_events(&mut self) -> Vec<LinkEvent> {
        std::mem::take(&mut self.events)
    }

    fn link_states(&self) -> Vec<FishLinkState> {
        self.fish
            .iter()
            .map(|&fish| FishLinkState {
                fish,
                link_up: true,
                last_sent: self.last.get(&fish).map(|w| w.describe()),
                ..Default::default()
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_commands_quantize_for_deduplication() {
        let a = WireCommand::from_command(Command::Gait { nu: 1.5, x: -0.3 }).unwrap();
        let b = WireCommand::from_command(Command::Gait {
            nu: 1.5004,
            x: -0.30004,
        })
        .unwrap();
        let c = WireCommand::from_command(Command::Gait { nu: 1.501, x: -0.3 }).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(
            WireCommand::from_command(Command::Gait { nu: 0.0, x: 0.2 }).unwrap(),
            WireCommand::Stop
        );
        assert!(
            WireCommand::from_command(Command::Gait {
                nu: f64::NAN,
                x: 0.0
            })
            .is_err()
        );
        assert!(WireCommand::from_command(Command::Gait { nu: 1.0, x: 9.0 }).is_err());
    }

    #[test]
    fn the_command_budget_follows_the_link_budget() {
        let mut c = RadioConfig::new(115_200);
        c.utilization = 1.0;
        let b = c.command_budget(14).unwrap();
        assert_eq!(b.capacity_bytes_per_s, 11_520.0);
        assert_eq!(b.heartbeat_bytes_per_s, 225.0);
        // 14 fish x (10 Hz x 28 B + 4 Hz x 14 B) = 4704 B/s
        assert!((b.fish_bytes_per_s - 4704.0).abs() < 1e-9);
        assert!((b.command_bytes_per_s - (11_520.0 - 225.0 - 4704.0)).abs() < 1e-9);
        assert!((b.gait_commands_per_s - b.command_bytes_per_s / 29.0).abs() < 1e-9);
        // 9600 baud cannot carry 14 fish's default FEEDBACK: a typed error.
        let e = RadioConfig::new(9600).command_budget(14).unwrap_err();
        assert!(e.to_string().contains("nothing left for commands"), "{e}");
        c.fish_feedback_hz = f64::NAN;
        assert!(c.command_budget(1).is_err());
    }
}
