//! The fish, their radio and the host's end of the link: every simulated
//! fish runs `shoal-fish`'s [`FishController`](shoal_fish::FishController)
//! on one node of a `shoal_link::radio::SimRadio`, and the host talks to
//! them only through a `shoal_link::session::Session` (address 0, node 0).
//!
//! Each physics step the run loop calls [`Fleet::step`] at the simulated
//! time t: the radio delivers what arrived by t; the host's session decodes
//! it (ACKs, heartbeats), runs its timers (heartbeats, retries) and
//! transmits; every fish's controller gets the bytes its node received in
//! `tick(t, rx, tx)`, its transmit bytes go on the air at t, and the angles
//! it returns are the servo targets of the step from t to t + dt
//! ([`Fleet::apply`]).
//!
//! The host's application (camera -> decision -> command) asks for
//! commands with [`Fleet::command`]: a SET_GAIT (nu, X), or STOP for
//! nu = 0 (the controller refuses SET_GAIT at 0 Hz; STOP is its idle
//! command). A command is sent only when it differs from the last one sent
//! to that fish in the protocol's units (1 mHz, 1e-4 rad), and the run loops
//! ask at most once per camera frame. [`Fleet::broadcast`] commands every
//! fish with one frame (the formation's common start). [`Fleet::command_cpg`]
//! sends a SET_CPG (the CPG's inputs directly: the formation-energy rail's
//! amplitude scale).
//!
//! On a radio shared with TDMA rounds of PHASE broadcasts ([`Rounds`], the
//! formation scenario) the host transmits only where neither its frames nor
//! the fish's expected acknowledgements can overlap a round, so the PHASE
//! frames keep their known constant delay.

use std::collections::VecDeque;

use serde::Serialize;
use shoal_link::radio::{RadioConfig, RadioStats, SimRadio};
use shoal_link::session::{Event, Session, SessionConfig};
use shoal_link::{
    Ack, AckResult, BROADCAST, Decoder, MAX_WIRE, Message, Mode, Packet, Phase, SetCpg, SetGait,
    SetHeading,
};

use crate::board::{Controller, HOST_ID, SimTable, command_in_force};
use crate::error::SimError;
use crate::world::World;

/// Radio node of the host.
pub const HOST_NODE: usize = 0;

/// Wire bytes of a frame carrying `m` (header, payload, CRC, COBS and the
/// two delimiters).
pub fn wire_bytes(m: Message) -> usize {
    Packet::new(0, 0, 0, m).wire_len()
}

/// Wire bytes of a PHASE frame (protocol version 2: 14).
pub fn phase_bytes() -> usize {
    wire_bytes(Message::Phase(Phase::default()))
}

/// Wire bytes of a SET_GAIT frame (15).
pub fn set_gait_bytes() -> usize {
    wire_bytes(Message::SetGait(SetGait::default()))
}

/// Wire bytes of an ACK frame, the fish's reply to a command (14).
pub fn ack_bytes() -> usize {
    wire_bytes(Message::Ack(Ack::default()))
}

/// The PHASE rounds of a TDMA schedule on the shared channel: fish i
/// broadcasts at `start_ns + i * slot_ns + k * period_ns`; a round lasts
/// `len_ns` (all fish's slots).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rounds {
    /// Broadcast period, ns.
    pub period_ns: u64,
    /// Start of a round within the period, ns.
    pub start_ns: u64,
    /// Length of a round, ns (`start_ns + len_ns <= period_ns`).
    pub len_ns: u64,
}

impl Rounds {
    /// Whether the interval [t, t + d) overlaps no round (a round may run
    /// past the end of its period into the next one).
    pub fn clear(&self, t_ns: u64, d_ns: u64) -> bool {
        if self.period_ns == 0 || self.len_ns == 0 {
            return true;
        }
        if d_ns + self.len_ns > self.period_ns {
            return false;
        }
        let period = i128::from(self.period_ns);
        let p = i128::from(t_ns % self.period_ns);
        let (d, start, len) = (
            i128::from(d_ns),
            i128::from(self.start_ns),
            i128::from(self.len_ns),
        );
        // The rounds near [p, p + d): the previous period's (its tail), this
        // period's and the next one's (d < period).
        (-1..=1).all(|m| {
            let a = start + m * period;
            !(p < a + len && a < p + d)
        })
    }
}

/// What a run's link did (`--json`: `link`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct LinkSummary {
    /// Baud rate of the shared channel.
    pub baud: u32,
    /// Commands (SET_GAIT, SET_CPG, STOP) the host's application sent, broadcasts
    /// included (first transmissions).
    pub commands_sent: u64,
    /// Retransmissions of commands by the session (no ACK in time).
    pub command_retries: u64,
    /// Commands the fish acknowledged as accepted.
    pub commands_accepted: u64,
    /// Commands the fish acknowledged as rejected or unsupported.
    pub commands_rejected: u64,
    /// Commands without an ACK after the session's tries.
    pub commands_failed: u64,
    /// Commands replaced by a newer one to the same fish before their ACK.
    pub commands_superseded: u64,
    /// Frames the host transmitted (commands, heartbeats, retries).
    pub host_frames: u64,
    /// Frames the fish transmitted (ACKs, heartbeats, PHASE).
    pub fish_frames: u64,
    /// Bytes on the air.
    pub bytes_sent: u64,
    /// (frame, receiver) deliveries lost on the air.
    pub frames_lost: u64,
    /// Fraction of the run's time the channel was busy.
    pub utilization: f64,
    /// Longest time a write waited for the channel, ms.
    pub max_queue_ms: f64,
    /// Longest time a write with a PHASE frame waited for the channel, ms
    /// (0 when the TDMA schedule holds).
    pub max_phase_queue_ms: f64,
    /// Commands the fish dropped as stale (older, by sequence number, than
    /// the last command they applied), summed over the fish.
    pub stale_commands: u64,
    /// Times a fish went to its safe state (host lost).
    pub safe_states: u64,
}

/// A note for the run's events: (time s, fish, kind, text).
pub type Note = (f64, Option<usize>, &'static str, String);

/// One fish's board on the radio.
#[derive(Debug, Clone)]
struct Board {
    ctl: Controller,
    angles: [f64; 3],
    mode: Mode,
    /// Counts what the node sends and receives (instrumentation only).
    tx_sniff: Decoder,
    rx_sniff: Decoder,
    phases_sent: u64,
    phases_received: u64,
}

/// What the host last sent a fish.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Sent {
    Gait(SetGait),
    Cpg(SetCpg),
    Stop,
}

/// The fish's controllers, the radio and the host's session; see the module
/// documentation.
#[derive(Debug, Clone)]
pub struct Fleet {
    boards: Vec<Board>,
    radio: SimRadio,
    cfg: RadioConfig,
    host: Session,
    host_decoder: Decoder,
    last: Vec<Option<Sent>>,
    last_seq: Vec<Option<u8>>,
    queue: VecDeque<Packet>,
    rounds: Option<Rounds>,
    dt_ns: u64,
    host_free_ns: u64,
    /// Intervals (ns) in which the fish's ACKs to the host's bursts are
    /// expected.
    replies: Vec<(u64, u64)>,
    tx: Vec<u8>,
    buf: [u8; MAX_WIRE],
    sent: Vec<(u64, Packet)>,
    notes: Vec<Note>,
    summary: LinkSummary,
    /// Per fish: whether its last acknowledged command was accepted.
    accepted: Vec<Option<bool>>,
}

impl Fleet {
    /// `configs.len()` fish (fish i has link address i + 1 on node i + 1),
    /// each loading `table`, on a radio `radio`, ticked every `dt_us`; PHASE
    /// `rounds` if the fish broadcast their phases in TDMA slots.
    pub fn new(
        configs: &[shoal_fish::FishConfig<f64>],
        table: &SimTable,
        radio: RadioConfig,
        dt_us: u32,
        rounds: Option<Rounds>,
    ) -> Result<Self, SimError> {
        let n = configs.len();
        let mut boards = Vec::with_capacity(n);
        for (i, c) in configs.iter().enumerate() {
            if usize::from(c.id) != i + 1 || c.host != HOST_ID {
                return Err(SimError::param(
                    "fish",
                    format!("fish {i} must have address {} under host 0", i + 1),
                ));
            }
            let ctl = Controller::new(*c, table.clone())?;
            boards.push(Board {
                mode: ctl.mode(),
                ctl,
                angles: [0.0; 3],
                tx_sniff: Decoder::new(),
                rx_sniff: Decoder::new(),
                phases_sent: 0,
                phases_received: 0,
            });
        }
        let host = Session::new(SessionConfig::new(HOST_ID, Mode::Host))?;
        Ok(Self {
            boards,
            radio: SimRadio::new(n + 1, radio.clone())?,
            summary: LinkSummary {
                baud: radio.baud,
                ..LinkSummary::default()
            },
            cfg: radio,
            host,
            host_decoder: Decoder::new(),
            last: vec![None; n],
            last_seq: vec![None; n + 1],
            queue: VecDeque::new(),
            rounds,
            dt_ns: u64::from(dt_us) * 1000,
            host_free_ns: 0,
            replies: Vec::new(),
            tx: vec![0; shoal_fish::OUTBOX * MAX_WIRE],
            buf: [0; MAX_WIRE],
            sent: Vec::new(),
            notes: Vec::new(),
            accepted: vec![None; n],
        })
    }

    /// Number of fish.
    pub fn len(&self) -> usize {
        self.boards.len()
    }

    /// Whether there is no fish.
    pub fn is_empty(&self) -> bool {
        self.boards.is_empty()
    }

    /// Fish `i`'s controller.
    pub fn controller(&self, i: usize) -> Option<&Controller> {
        self.boards.get(i).map(|b| &b.ctl)
    }

    /// Fish `i`'s controller, mutably: for the experiment's settings that
    /// the protocol has no message for (the formation's initial phases and
    /// coupling).
    pub fn controller_mut(&mut self, i: usize) -> Option<&mut Controller> {
        self.boards.get_mut(i).map(|b| &mut b.ctl)
    }

    /// Fish `i`'s servo targets (the angles of its last tick).
    pub fn angles(&self, i: usize) -> [f64; 3] {
        self.boards.get(i).map(|b| b.angles).unwrap_or([0.0; 3])
    }

    /// The (nu, X) command fish `i` has in force ((0, 0) when stopped).
    pub fn command_in_force(&self, i: usize) -> (f64, f64) {
        self.boards
            .get(i)
            .map(|b| command_in_force(&b.ctl))
            .unwrap_or((0.0, 0.0))
    }

    /// Fish `i`'s CPG phases phi_1..3 (rad).
    pub fn phases(&self, i: usize) -> [f64; 3] {
        self.boards
            .get(i)
            .map(|b| shoal_cpg::Cpg::phases(b.ctl.cpg()))
            .unwrap_or([0.0; 3])
    }

    fn message(nu: f64, x: f64) -> Result<Sent, SimError> {
        if nu == 0.0 {
            return Ok(Sent::Stop);
        }
        SetGait::new(nu, x)
            .map(Sent::Gait)
            .map_err(|e| SimError::param("command", format!("nu = {nu} Hz, X = {x} rad: {e}")))
    }

    fn to_message(s: Sent) -> Message {
        match s {
            Sent::Gait(g) => Message::SetGait(g),
            Sent::Cpg(c) => Message::SetCpg(c),
            Sent::Stop => Message::Stop,
        }
    }

    /// The host sends fish `i` a SET_CPG `cpg` (the CPG's inputs nu, R_i,
    /// biases, X_i of eqs. 3.5-3.8 directly) at `now_us`: sent (true)
    /// unless it equals the last command sent to that fish (the protocol's
    /// units: 1 mHz, 1e-4 rad).
    pub fn command_cpg(&mut self, i: usize, cpg: SetCpg, now_us: u64) -> Result<bool, SimError> {
        let msg = Sent::Cpg(cpg);
        let last = self
            .last
            .get_mut(i)
            .ok_or_else(|| SimError::param("fish", format!("no fish {i}")))?;
        if *last == Some(msg) {
            return Ok(false);
        }
        *last = Some(msg);
        self.summary.commands_sent += 1;
        self.host
            .send((i + 1) as u8, Self::to_message(msg), now_us / 1000);
        Ok(true)
    }

    /// The host asks fish `i` for (nu, X) (nu = 0: STOP) at `now_us`: sent
    /// (true) unless it equals the last command sent to that fish in the
    /// protocol's units. Values the protocol cannot carry are an error.
    pub fn command(&mut self, i: usize, nu: f64, x: f64, now_us: u64) -> Result<bool, SimError> {
        let msg = Self::message(nu, x)?;
        let last = self
            .last
            .get_mut(i)
            .ok_or_else(|| SimError::param("fish", format!("no fish {i}")))?;
        if *last == Some(msg) {
            return Ok(false);
        }
        *last = Some(msg);
        self.summary.commands_sent += 1;
        self.host
            .send((i + 1) as u8, Self::to_message(msg), now_us / 1000);
        Ok(true)
    }

    /// The host sends fish `i` a SET_HEADING at `now_us`: the on-board
    /// heading hold of heading `target` (rad) with gain `gain` and offset
    /// saturation `limit` (rad), or the hold off (`None`). Values the
    /// protocol cannot carry are an error; the fish's own checks answer
    /// with its ACK (counted in the link summary).
    pub fn heading(
        &mut self,
        i: usize,
        hold: Option<(f64, f64, f64)>,
        now_us: u64,
    ) -> Result<(), SimError> {
        if i >= self.boards.len() {
            return Err(SimError::param("fish", format!("no fish {i}")));
        }
        let m = match hold {
            Some((target, gain, limit)) => SetHeading::new(target, gain, limit).map_err(|e| {
                SimError::param("heading", format!("target {target} rad, gain {gain}: {e}"))
            })?,
            None => SetHeading::off(),
        };
        self.summary.commands_sent += 1;
        self.host
            .send((i + 1) as u8, Message::SetHeading(m), now_us / 1000);
        Ok(())
    }

    /// Fish `i`'s heading sensor reads `yaw` (rad; the simulated head's
    /// yaw): the on-board program's input before its next tick. A
    /// non-finite value is refused by the controller (error).
    pub fn sense_heading(&mut self, i: usize, yaw: f64) -> Result<(), SimError> {
        let b = self
            .boards
            .get_mut(i)
            .ok_or_else(|| SimError::param("fish", format!("no fish {i}")))?;
        Ok(b.ctl.set_heading(yaw)?)
    }

    /// The host commands every fish at once with one broadcast frame (not
    /// acknowledged).
    pub fn broadcast(&mut self, nu: f64, x: f64, now_us: u64) -> Result<(), SimError> {
        let msg = Self::message(nu, x)?;
        for l in self.last.iter_mut() {
            *l = Some(msg);
        }
        self.summary.commands_sent += 1;
        self.host
            .send(BROADCAST, Self::to_message(msg), now_us / 1000);
        Ok(())
    }

    fn air_ns(&self, bytes: usize) -> u64 {
        bytes as u64 * self.cfg.byte_ns()
    }

    fn send_on_air(
        &mut self,
        node: usize,
        len: usize,
        now_ns: u64,
    ) -> Result<(u64, f64), SimError> {
        let end = if node == HOST_NODE {
            self.radio.send(node, &self.buf[..len], now_ns)
        } else {
            self.radio.send(node, &self.tx[..len], now_ns)
        }?;
        let waited = end.saturating_sub(self.air_ns(len) + now_ns) as f64 * 1e-6;
        self.summary.max_queue_ms = self.summary.max_queue_ms.max(waited);
        self.summary.bytes_sent += len as u64;
        Ok((end, waited))
    }

    /// One link step at `now_us` (see the module documentation).
    pub fn step(&mut self, now_us: u64) -> Result<(), SimError> {
        let now_ns = now_us * 1000;
        let now_ms = now_us / 1000;
        self.radio.advance(now_ns);
        // The host receives and runs its session's timers.
        let rx = self.radio.recv(HOST_NODE);
        for &b in &rx {
            if let Some(Ok(p)) = self.host_decoder.push(b) {
                // The host's application reads nothing from the fish (it
                // sees the camera): ACKs and heartbeats are the session's.
                let _ = self.host.receive(&p, now_ms);
            }
        }
        self.host.poll(now_ms);
        while let Some(e) = self.host.pop_event() {
            self.on_event(e, now_ns);
        }
        while let Some(p) = self.host.pop_outgoing() {
            if p.message.is_command() && p.header.dst != BROADCAST {
                // A newer command to the same fish replaces a queued one of
                // its kind (a gait: SET_GAIT, SET_CPG or STOP; a SET_HEADING).
                let heading = |m: &Message| matches!(m, Message::SetHeading(_));
                self.queue.retain(|q| {
                    !(q.message.is_command()
                        && q.header.dst == p.header.dst
                        && heading(&q.message) == heading(&p.message))
                });
            }
            self.queue.push_back(p);
        }
        self.transmit_host(now_ns)?;
        // The fish.
        for k in 0..self.boards.len() {
            let rx = self.radio.recv(k + 1);
            let b = &mut self.boards[k];
            b.rx_sniff.feed_packets(&rx, |p| {
                if matches!(p.message, Message::Phase(_)) {
                    b.phases_received += 1;
                }
            });
            let out = b.ctl.tick(now_us, &rx, &mut self.tx);
            b.angles = out.angles;
            let n = out.tx_len;
            if n > 0 {
                let b = &mut self.boards[k];
                let (mut frames, mut phases) = (0, 0);
                b.tx_sniff.feed_packets(&self.tx[..n], |p| {
                    frames += 1;
                    if matches!(p.message, Message::Phase(_)) {
                        phases += 1;
                    }
                });
                b.phases_sent += phases;
                self.summary.fish_frames += frames;
                let (_, waited) = self.send_on_air(k + 1, n, now_ns)?;
                if phases > 0 {
                    self.summary.max_phase_queue_ms = self.summary.max_phase_queue_ms.max(waited);
                }
            }
            let b = &mut self.boards[k];
            let mode = b.ctl.mode();
            if mode != b.mode {
                if mode == Mode::Safe {
                    self.summary.safe_states += 1;
                    self.notes.push((
                        now_ns as f64 * 1e-9,
                        Some(k),
                        "safe",
                        format!("fish {k}: host lost, safe state"),
                    ));
                }
                b.mode = mode;
            }
        }
        Ok(())
    }

    /// Transmits the host's queue as far as the PHASE rounds allow: a burst
    /// of frames from `start` (after the host's own frames still on the air)
    /// goes out only if neither the frames nor the fish's replies (an ACK
    /// per unicast command: from one latency after the first frame to the
    /// end of the burst plus the latency, the ACKs' air time and two ticks)
    /// overlap a round, nor the replies still expected to earlier bursts
    /// (which the new frames would delay).
    fn transmit_host(&mut self, now_ns: u64) -> Result<(), SimError> {
        let start = now_ns.max(self.host_free_ns);
        self.replies.retain(|r| r.1 > now_ns);
        let lat = self.cfg.latency_ns;
        let first = self
            .queue
            .front()
            .map(|p| self.air_ns(p.wire_len()))
            .unwrap_or(0);
        let (mut burst, mut acks) = (0u64, 0u64);
        while let Some(p) = self.queue.front().copied() {
            let air = self.air_ns(p.wire_len());
            let ack = if p.message.is_command() && p.header.dst != BROADCAST {
                self.air_ns(ack_bytes())
            } else {
                0
            };
            if let Some(r) = self.rounds {
                let frames = (start, start + burst + air);
                let reply = (
                    start + first + lat,
                    start + burst + air + lat + acks + ack + 2 * self.dt_ns,
                );
                let apart = |a: (u64, u64)| self.replies.iter().all(|b| a.1 <= b.0 || b.1 <= a.0);
                let ok = r.clear(frames.0, frames.1 - frames.0)
                    && apart(frames)
                    && (acks + ack == 0 || (r.clear(reply.0, reply.1 - reply.0) && apart(reply)));
                if !ok {
                    break;
                }
            }
            burst += air;
            acks += ack;
            self.queue.pop_front();
            let len = p.encode(&mut self.buf)?;
            self.summary.host_frames += 1;
            if p.message.is_command() {
                let dst = usize::from(p.header.dst);
                if let Some(s) = self.last_seq.get_mut(dst) {
                    if *s == Some(p.header.seq) {
                        self.summary.command_retries += 1;
                    }
                    *s = Some(p.header.seq);
                }
                self.sent.push((now_ns, p));
            }
            self.host_free_ns = self.send_on_air(HOST_NODE, len, now_ns)?.0;
        }
        if acks > 0 {
            self.replies.push((
                start + first + lat,
                start + burst + lat + acks + 2 * self.dt_ns,
            ));
        }
        Ok(())
    }

    fn on_event(&mut self, e: Event, now_ns: u64) {
        let t = now_ns as f64 * 1e-9;
        let fish = |peer: u8| usize::from(peer).checked_sub(1);
        match e {
            Event::Acked {
                peer,
                result: AckResult::Accepted,
                ..
            } => {
                self.summary.commands_accepted += 1;
                if let Some(a) = fish(peer).and_then(|i| self.accepted.get_mut(i)) {
                    *a = Some(true);
                }
            }
            Event::Acked {
                peer, result, seq, ..
            } => {
                self.summary.commands_rejected += 1;
                if let Some(a) = fish(peer).and_then(|i| self.accepted.get_mut(i)) {
                    *a = Some(false);
                }
                self.notes.push((
                    t,
                    fish(peer),
                    "rejected",
                    format!("fish {peer} answered command {seq} with {result:?}"),
                ));
            }
            Event::CommandFailed { peer, seq, .. } => {
                self.summary.commands_failed += 1;
                // Send the next command whatever it is.
                if let Some(l) = fish(peer).and_then(|i| self.last.get_mut(i)) {
                    *l = None;
                }
                self.notes.push((
                    t,
                    fish(peer),
                    "command_failed",
                    format!("no ACK from address {peer} for command {seq}"),
                ));
            }
            Event::Superseded { .. } => self.summary.commands_superseded += 1,
            Event::LinkLost { peer } => self.notes.push((
                t,
                fish(peer),
                "link_lost",
                format!("host: address {peer} silent"),
            )),
            _ => {}
        }
    }

    /// What the host's session knows of each fish, as a host controller
    /// sees it: whether the fish is heard (its heartbeats and ACKs) and
    /// whether its last acknowledged command was accepted. `safe` is
    /// false: the simulated fish send no FEEDBACK, the only message that
    /// reports the safe state.
    pub fn telemetry(&self) -> shoal_control::Telemetry {
        shoal_control::Telemetry {
            fish: (0..self.boards.len())
                .map(|i| {
                    let a = (i + 1) as u8;
                    shoal_control::FishLink {
                        fish: a,
                        link_up: self.host.link_up(a),
                        last_command_accepted: self.accepted.get(i).copied().flatten(),
                        safe: false,
                    }
                })
                .collect(),
        }
    }

    /// Sets every fish's servo targets in `world` to its controller's angles.
    pub fn apply(&self, world: &mut World) -> Result<(), SimError> {
        for (i, b) in self.boards.iter().enumerate() {
            world.set_targets(i, b.angles)?;
        }
        Ok(())
    }

    /// The commands the host transmitted: (time ns, packet), in order.
    pub fn sent(&self) -> &[(u64, Packet)] {
        &self.sent
    }

    /// Takes the notes gathered so far (link events worth a run event).
    pub fn take_notes(&mut self) -> Vec<Note> {
        std::mem::take(&mut self.notes)
    }

    /// The radio's counters.
    pub fn radio_stats(&self) -> RadioStats {
        self.radio.stats()
    }

    /// The radio's configuration.
    pub fn radio_config(&self) -> &RadioConfig {
        &self.cfg
    }

    /// PHASE frames broadcast by all fish, and decoded by all fish.
    pub fn phase_counts(&self) -> (u64, u64) {
        self.boards.iter().fold((0, 0), |(s, r), b| {
            (s + b.phases_sent, r + b.phases_received)
        })
    }

    /// Frames the fish's controllers decoded, and dropped as corrupt (bad
    /// COBS, CRC, length ...), summed over the fish.
    pub fn decoder_counts(&self) -> (u64, u64) {
        self.boards.iter().fold((0, 0), |(ok, bad), b| {
            let s = b.ctl.status().decoder;
            (ok + u64::from(s.frames), bad + u64::from(s.errors()))
        })
    }

    /// The link summary at simulated time `t_end` (s).
    pub fn summary(&self, t_end: f64) -> LinkSummary {
        let mut s = self.summary;
        s.stale_commands = self
            .boards
            .iter()
            .map(|b| u64::from(b.ctl.status().link.stale_commands))
            .sum();
        let st = self.radio.stats();
        s.frames_lost = st.lost;
        s.utilization = if t_end > 0.0 {
            (st.bytes_sent * self.cfg.byte_ns()) as f64 * 1e-9 / t_end
        } else {
            0.0
        };
        s
    }
}

/// The bytes per second the link needs at most: every fish commanded once
/// per camera frame (SET_GAIT and its ACK), heartbeats of the fish and the
/// host at 1 Hz (shoal_link::budget's reservation) and PHASE broadcasts at
/// `phase_hz` per fish; as a fraction of the channel's capacity at `baud`.
pub fn worst_case_load(
    baud: u32,
    fish: usize,
    camera_period: f64,
    phase_hz: f64,
) -> Result<f64, SimError> {
    let mut cfg = shoal_link::budget::BudgetConfig::new(baud, fish as u32);
    cfg.heartbeat_hz = 1.0;
    let b = shoal_link::budget::budget(&cfg)?;
    let commands = fish as f64 * (set_gait_bytes() + ack_bytes()) as f64 / camera_period;
    let phases = fish as f64 * phase_hz * b.phase_frame_bytes as f64;
    Ok((b.heartbeat_bytes_per_s + commands + phases) / b.bytes_per_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_sizes_of_protocol_version_2() {
        assert_eq!((phase_bytes(), set_gait_bytes(), ack_bytes()), (14, 15, 14));
    }

    #[test]
    fn rounds_block_exactly_their_interval() {
        // Period 200 ms, round [186, 201) ms.
        let r = Rounds {
            period_ns: 200_000_000,
            start_ns: 186_000_000,
            len_ns: 15_000_000,
        };
        let ms = 1_000_000;
        assert!(r.clear(ms, 185 * ms));
        assert!(!r.clear(ms, 186 * ms));
        // The round's tail runs into the next period: [0, 1) ms is taken.
        assert!(!r.clear(0, 10 * ms));
        assert!(!r.clear(200 * ms, 10 * ms));
        assert!(!r.clear(190 * ms, ms));
        assert!(r.clear(201 * ms, 100 * ms));
        // The next period's round, and an interval longer than the gap.
        assert!(!r.clear(380 * ms, 10 * ms));
        assert!(!r.clear(0, 190 * ms));
        let none = Rounds {
            period_ns: 200_000_000,
            start_ns: 0,
            len_ns: 0,
        };
        assert!(none.clear(5, 1_000_000_000));
    }

    #[test]
    fn worst_case_budget_of_the_command_radio() {
        // 5 fish, one SET_GAIT + ACK per 40 ms frame each, heartbeats of 6
        // nodes at 1 Hz: (5 * 29 / 0.04 + 6 * 15) / 11520.
        let l = worst_case_load(115_200, 5, 0.04, 0.0).unwrap();
        assert!(
            (l - (5.0 * 29.0 / 0.04 + 90.0) / 11_520.0).abs() < 1e-12,
            "{l}"
        );
        assert!(worst_case_load(115_200, 14, 0.04, 0.0).unwrap() < 1.0);
        assert!(worst_case_load(9_600, 2, 0.04, 0.0).unwrap() > 1.0);
        // PHASE at 5 Hz adds 14 bytes per fish and broadcast.
        let p = worst_case_load(115_200, 7, 0.04, 5.0).unwrap();
        let q = worst_case_load(115_200, 7, 0.04, 0.0).unwrap();
        assert!((p - q - 7.0 * 5.0 * 14.0 / 11_520.0).abs() < 1e-12);
    }
}
