//! The virtual robot: the firmware side of the link, driving a `shoal-cpg`
//! CPG (thesis ch. 3) at a fixed control rate (std).
//!
//! [`RobotFirmware`] is sans-I/O (bytes and the caller's clock in, bytes out),
//! so it runs in simulated time over [`crate::radio::SimRadio`] or in real time
//! over a serial port with [`run_robot`]. It decodes commands, maps SET_GAIT
//! through the transition layer (§3.1.4; commands outside its range are
//! acknowledged as `Rejected`), applies SET_CPG directly (eqs. 3.5-3.8), sends
//! FEEDBACK to the host and PHASE broadcasts, and goes to its safe state when
//! the host falls silent for the session's link time-out.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use shoal_cpg::{Command, Cpg, LinearCpg, TransitionLayer};

use crate::decoder::{Decoder, DecoderStats};
use crate::error::{Error, Result};
use crate::fixed::{Angle, Freq, Phase16, TAU, Voltage};
use crate::frame::{BROADCAST, MAX_WIRE, Packet};
use crate::message::{AckResult, Feedback, Message, Mode, Phase, SetCpg, SetGait};
use crate::session::{Event, Session, SessionConfig};
use crate::transport::Transport;

/// What the robot does when its host falls silent.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SafeAction {
    /// Stop undulating: amplitudes and offsets go to 0 (the fish glides to a
    /// halt; the oscillator keeps running at the table's lowest frequency).
    Stop,
    /// Hold a given gait (ν in Hz, X in rad) through the transition layer.
    Gait {
        /// Frequency ν (Hz).
        nu: f64,
        /// Direction offset X (rad).
        x: f64,
    },
}

/// Configuration of the virtual robot.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotConfig {
    /// Session settings (own id, heartbeat, link time-out, ack/retry).
    pub session: SessionConfig,
    /// Address of the host whose silence triggers the safe state.
    pub host: u8,
    /// CPG control rate (Hz), in (0, 10000].
    pub control_hz: f64,
    /// FEEDBACK rate (Hz), >= 0 (0: none).
    pub feedback_hz: f64,
    /// PHASE broadcast rate (Hz), >= 0 (0: none).
    pub phase_hz: f64,
    /// Safe state.
    pub safe: SafeAction,
    /// Battery voltage reported in heartbeats (V).
    pub battery_v: f64,
}

impl RobotConfig {
    /// Robot `id` talking to host 0: 50 Hz control, 10 Hz feedback, 4 Hz phase
    /// broadcasts, safe state = stop.
    pub fn new(id: u8) -> Self {
        RobotConfig {
            session: SessionConfig::new(id, Mode::Idle),
            host: 0,
            control_hz: 50.0,
            feedback_hz: 10.0,
            phase_hz: 4.0,
            safe: SafeAction::Stop,
            battery_v: 5.0,
        }
    }

    fn validate(&self) -> Result<()> {
        self.session.validate()?;
        let bad = |what: &str, v: f64| Error::Parameter(format!("{what} = {v} is invalid"));
        if !(self.control_hz.is_finite() && self.control_hz > 0.0 && self.control_hz <= 10_000.0) {
            return Err(bad("control rate", self.control_hz));
        }
        for (w, v) in [
            ("feedback rate", self.feedback_hz),
            ("phase rate", self.phase_hz),
        ] {
            if !(v.is_finite() && v >= 0.0 && v <= self.control_hz) {
                return Err(bad(w, v));
            }
        }
        Voltage::from_si(self.battery_v)?;
        Ok(())
    }
}

/// A snapshot of the robot, for tests, logs and the CLI.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotStatus {
    /// Robot clock (ms).
    pub t_ms: u64,
    /// Mode.
    pub mode: Mode,
    /// Commanded ν (Hz) in force.
    pub cmd_nu: f64,
    /// Commanded X (rad) in force.
    pub cmd_x: f64,
    /// Measured frequency φ̇_1 / 2π (Hz).
    pub nu: f64,
    /// Joint angles θ_i (rad).
    pub theta: [f64; 3],
    /// Amplitude states r_i (rad).
    pub r: [f64; 3],
    /// Whether the host is heard.
    pub host_link_up: bool,
    /// Robot time the host was last heard (ms), if ever.
    pub host_last_heard_ms: Option<u64>,
    /// Commands applied.
    pub commands: u64,
    /// Decoder counters.
    pub decoder: DecoderStats,
    /// Mode changes so far: (t_ms, mode).
    pub transitions: Vec<(u64, Mode)>,
}

/// The firmware state machine; see the module documentation.
pub struct RobotFirmware {
    cfg: RobotConfig,
    session: Session,
    decoder: Decoder,
    cpg: LinearCpg<f64, 3>,
    layer: TransitionLayer<f64>,
    mode: Mode,
    cmd_nu: f64,
    cmd_x: f64,
    period_us: u64,
    steps: u64,
    next_feedback_us: u64,
    next_phase_us: u64,
    now_ms: u64,
    commands: u64,
    transitions: Vec<(u64, Mode)>,
}

fn stop_command(layer: &TransitionLayer<f64>) -> Result<Command<f64, 3>> {
    let nu = layer.table().range().0;
    Command::new(nu, [0.0; 3], [0.0; 3], &[0.0, 0.0]).map_err(cpg_err)
}

fn cpg_err(e: shoal_cpg::CpgError) -> Error {
    Error::Parameter(e.to_string())
}

impl RobotFirmware {
    /// A robot in idle mode (zero amplitude) at time 0.
    pub fn new(cfg: RobotConfig) -> Result<Self> {
        cfg.validate()?;
        if cfg.host == BROADCAST || cfg.host == cfg.session.id {
            return Err(Error::Parameter(format!(
                "host address {} must differ from the robot's ({}) and from 255",
                cfg.host, cfg.session.id
            )));
        }
        let layer = TransitionLayer::default();
        if let SafeAction::Gait { nu, x } = cfg.safe {
            // A safe gait the transition layer (§3.1.4) rejects would only be
            // found out when the host falls silent.
            layer
                .command(nu, x)
                .map_err(|e| Error::Parameter(format!("safe gait (nu = {nu}, X = {x}): {e}")))?;
        }
        let cpg = LinearCpg::new(stop_command(&layer)?).map_err(cpg_err)?;
        let mut session = Session::new(cfg.session.clone())?;
        session.set_mode(Mode::Idle);
        let battery = Voltage::from_si(cfg.battery_v)?;
        session.set_heartbeat_fields(0, battery, 0);
        let period_us = ((1e6 / cfg.control_hz).round() as u64).max(1);
        Ok(RobotFirmware {
            cfg,
            session,
            decoder: Decoder::new(),
            cpg,
            cmd_nu: layer.table().range().0,
            layer,
            mode: Mode::Idle,
            cmd_x: 0.0,
            period_us,
            steps: 0,
            next_feedback_us: 0,
            next_phase_us: 0,
            now_ms: 0,
            commands: 0,
            transitions: vec![(0, Mode::Idle)],
        })
    }

    /// The robot's address.
    pub fn id(&self) -> u8 {
        self.cfg.session.id
    }

    /// The session (peers, counters).
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The CPG.
    pub fn cpg(&self) -> &LinearCpg<f64, 3> {
        &self.cpg
    }

    /// Current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    fn set_mode(&mut self, mode: Mode) {
        if mode != self.mode {
            self.mode = mode;
            self.session.set_mode(mode);
            self.transitions.push((self.now_ms, mode));
        }
    }

    /// A snapshot.
    pub fn status(&self) -> RobotStatus {
        let s = self.cpg.state();
        RobotStatus {
            t_ms: self.now_ms,
            mode: self.mode,
            cmd_nu: self.cmd_nu,
            cmd_x: self.cmd_x,
            nu: s.dphi[0] / TAU,
            theta: s.theta(),
            r: s.r,
            host_link_up: self.session.link_up(self.cfg.host),
            host_last_heard_ms: self.session.peer(self.cfg.host).map(|p| p.last_heard_ms),
            commands: self.commands,
            decoder: *self.decoder.stats(),
            transitions: self.transitions.clone(),
        }
    }

    fn apply_gait(&mut self, nu: f64, x: f64) -> AckResult {
        match self.layer.command(nu, x) {
            Ok(c) => match self.cpg.set_command(c) {
                Ok(()) => {
                    self.cmd_nu = nu;
                    self.cmd_x = x;
                    AckResult::Accepted
                }
                Err(_) => AckResult::Rejected,
            },
            Err(_) => AckResult::Rejected,
        }
    }

    fn apply_cpg(&mut self, c: &SetCpg) -> AckResult {
        let cmd = Command::new(
            c.nu.si(),
            [c.r[0].si(), c.r[1].si(), c.r[2].si()],
            [c.x[0].si(), c.x[1].si(), c.x[2].si()],
            &[c.bias[0].si(), c.bias[1].si()],
        );
        match cmd.and_then(|cmd| self.cpg.set_command(cmd)) {
            Ok(()) => {
                self.cmd_nu = c.nu.si();
                self.cmd_x = c.x[0].si();
                AckResult::Accepted
            }
            Err(_) => AckResult::Rejected,
        }
    }

    fn apply_stop(&mut self) -> AckResult {
        match stop_command(&self.layer).and_then(|c| self.cpg.set_command(c).map_err(cpg_err)) {
            Ok(()) => {
                self.cmd_nu = self.layer.table().range().0;
                self.cmd_x = 0.0;
                AckResult::Accepted
            }
            Err(_) => AckResult::Rejected,
        }
    }

    fn enter_safe(&mut self) {
        match self.cfg.safe {
            SafeAction::Stop => {
                self.apply_stop();
            }
            SafeAction::Gait { nu, x } => {
                if self.apply_gait(nu, x) != AckResult::Accepted {
                    self.apply_stop();
                }
            }
        }
        self.set_mode(Mode::Safe);
    }

    fn on_packet(&mut self, p: Packet, now_ms: u64) {
        let Some(p) = self.session.receive(&p, now_ms) else {
            return;
        };
        let result = match p.message {
            Message::SetGait(SetGait { nu, x }) => {
                let r = self.apply_gait(nu.si(), x.si());
                if r == AckResult::Accepted {
                    self.set_mode(Mode::Swim);
                }
                Some(r)
            }
            Message::SetCpg(c) => {
                let r = self.apply_cpg(&c);
                if r == AckResult::Accepted {
                    self.set_mode(Mode::Swim);
                }
                Some(r)
            }
            Message::Stop => {
                let r = self.apply_stop();
                self.set_mode(Mode::Idle);
                Some(r)
            }
            _ => None,
        };
        if let Some(r) = result {
            self.commands += 1;
            self.session.ack(&p, r, now_ms);
        }
    }

    /// Feeds received bytes (any chunking) at robot time `now_ms`.
    pub fn handle_bytes(&mut self, bytes: &[u8], now_ms: u64) {
        self.now_ms = self.now_ms.max(now_ms);
        for &b in bytes {
            if let Some(Ok(p)) = self.decoder.push(b) {
                self.on_packet(p, self.now_ms);
            }
        }
    }

    /// Advances to robot time `now_ms`: CPG steps at the control rate, feedback
    /// and phase broadcasts when due, heartbeats, retries and link-loss
    /// detection (host lost: safe state).
    pub fn tick(&mut self, now_ms: u64) {
        self.now_ms = self.now_ms.max(now_ms);
        let now_us = self.now_ms * 1000;
        let dt = self.period_us as f64 * 1e-6;
        while (self.steps + 1) * self.period_us <= now_us {
            self.steps += 1;
            let t_us = self.steps * self.period_us;
            // The CPG's own checks make a failed step impossible for valid
            // commands; a failure would leave the state unchanged.
            let _ = self.cpg.step(dt);
            self.cpg.wrap_phases();
            let t_ms = t_us / 1000;
            if self.cfg.feedback_hz > 0.0 && t_us >= self.next_feedback_us {
                self.next_feedback_us = t_us + (1e6 / self.cfg.feedback_hz) as u64;
                let fb = self.feedback(t_ms);
                self.session
                    .send(self.cfg.host, Message::Feedback(fb), t_ms);
            }
            if self.cfg.phase_hz > 0.0 && t_us >= self.next_phase_us {
                self.next_phase_us = t_us + (1e6 / self.cfg.phase_hz) as u64;
                let s = self.cpg.state();
                let nu = (s.dphi[0] / TAU).clamp(0.0, crate::fixed::FreqCoarse::MAX);
                if let Ok(ph) = Phase::new(s.phi[0], nu) {
                    self.session.send(BROADCAST, Message::Phase(ph), t_ms);
                }
            }
        }
        let rx_errors = self.decoder.stats().errors();
        let battery = Voltage::from_si(self.cfg.battery_v).unwrap_or_default();
        self.session.set_heartbeat_fields(0, battery, rx_errors);
        self.session.poll(self.now_ms);
        while let Some(e) = self.session.pop_event() {
            if e == (Event::LinkLost {
                peer: self.cfg.host,
            }) {
                self.enter_safe();
            }
        }
    }

    fn feedback(&self, t_ms: u64) -> Feedback {
        let s = self.cpg.state();
        let th = s.theta();
        let angle = |v: f64| Angle::from_si(v.clamp(Angle::MIN, Angle::MAX)).unwrap_or_default();
        Feedback {
            t_ms: t_ms as u32,
            phase: Phase16::from_si(s.phi[0]).unwrap_or_default(),
            nu: Freq::from_si((s.dphi[0] / TAU).clamp(0.0, Freq::MAX)).unwrap_or_default(),
            x: angle(s.x[0]),
            theta: [angle(th[0]), angle(th[1]), angle(th[2])],
            mode: self.mode,
        }
    }

    /// Encodes every queued packet onto `out` (wire bytes).
    pub fn drain_wire(&mut self, out: &mut Vec<u8>) {
        let mut buf = [0u8; MAX_WIRE];
        while let Some(p) = self.session.pop_outgoing() {
            if let Ok(n) = p.encode(&mut buf) {
                out.extend_from_slice(&buf[..n]);
            }
        }
    }

    /// Takes every queued packet (for simulations that route packets).
    pub fn drain_packets(&mut self) -> Vec<Packet> {
        std::iter::from_fn(|| self.session.pop_outgoing()).collect()
    }
}

/// Runs the firmware in real time on `transport` until `stop` is set.
///
/// The loop waits for input at most until the next control tick, so the CPG
/// runs at `control_hz`. Read errors (e.g. the host closed a pseudo-terminal)
/// count as silence: the robot keeps running and falls back to its safe state
/// after the link time-out. `status` (if given) is updated every tick, and
/// `on_transition` is called on every mode change.
pub fn run_robot<T: Transport>(
    mut transport: T,
    cfg: RobotConfig,
    stop: Arc<AtomicBool>,
    status: Option<Arc<Mutex<RobotStatus>>>,
    mut on_transition: impl FnMut(u64, Mode),
) -> Result<RobotStatus> {
    let mut fw = RobotFirmware::new(cfg)?;
    let start = Instant::now();
    let period = Duration::from_micros(fw.period_us);
    let mut buf = [0u8; 256];
    let mut out = Vec::new();
    let mut seen = 1;
    on_transition(0, Mode::Idle);
    while !stop.load(Ordering::Relaxed) {
        let now = start.elapsed().as_millis() as u64;
        let t0 = Instant::now();
        match transport.read(&mut buf, period) {
            Ok(n) => {
                fw.handle_bytes(&buf[..n], start.elapsed().as_millis() as u64);
                // A closed peer can make reads return at once with nothing:
                // never spin.
                if n == 0 && t0.elapsed() < period / 2 {
                    std::thread::sleep(period / 2);
                }
            }
            Err(_) => std::thread::sleep(period),
        }
        let now = now.max(start.elapsed().as_millis() as u64);
        fw.tick(now);
        fw.drain_wire(&mut out);
        if !out.is_empty() {
            // A write error is silence too: the host is gone.
            let _ = transport.write_all(&out);
            out.clear();
        }
        if fw.transitions.len() > seen {
            for &(t, m) in &fw.transitions[seen..] {
                on_transition(t, m);
            }
            seen = fw.transitions.len();
        }
        if let Some(mut g) = status.as_ref().and_then(|s| s.lock().ok()) {
            *g = fw.status();
        }
    }
    Ok(fw.status())
}
