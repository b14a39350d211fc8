//! A whole link in simulated time: one host and `n` virtual robots on a
//! [`SimRadio`], with an optional MCAP log (std).
//!
//! Used by tests, the Python package and as the template for the simulator's
//! formation coupling: everything runs on one simulated clock (1 ms steps),
//! deterministically from the radio's seed.

use std::io::{Seek, Write};

use shoal_cpg::Cpg;

use crate::decoder::{Decoder, DecoderStats};
use crate::error::{Error, Result};
use crate::frame::MAX_WIRE;
use crate::mcap_log::{McapLogger, TELEMETRY_SCHEMA_NAME, Telemetry, foxglove, telemetry_schema};
use crate::message::{Message, Mode, SetGait};
use crate::radio::{RadioConfig, RadioStats, SimRadio};
use crate::robot::{RobotConfig, RobotFirmware, RobotStatus};
use crate::session::{Event, Session, SessionConfig};

/// One scheduled command of the host.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitStep {
    /// When the host sends it (s).
    pub t_s: f64,
    /// Frequency ν (Hz).
    pub nu: f64,
    /// Direction offset X (rad).
    pub x: f64,
}

/// Inputs of [`simulate_link`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimLinkConfig {
    /// Number of robots (ids 1..=fish), 1..=254.
    pub fish: usize,
    /// Simulated duration (s), in (0, 3600].
    pub duration_s: f64,
    /// The radio.
    pub radio: RadioConfig,
    /// The host's gait commands, sent to every robot.
    pub schedule: Vec<GaitStep>,
    /// If set, the host goes silent (crashes) at this time (s).
    pub host_silent_after_s: Option<f64>,
    /// Robot settings (the id is set per robot).
    pub robot: RobotConfig,
    /// Host session settings (id 0).
    pub host: SessionConfig,
}

impl SimLinkConfig {
    /// `fish` robots at 9600 baud (seeded), 1 Hz straight ahead from t = 0.5 s.
    pub fn new(fish: usize, duration_s: f64, seed: u64) -> Self {
        SimLinkConfig {
            fish,
            duration_s,
            radio: RadioConfig::new(9600, seed),
            schedule: vec![GaitStep {
                t_s: 0.5,
                nu: 1.0,
                x: 0.0,
            }],
            host_silent_after_s: None,
            robot: RobotConfig::new(1),
            host: SessionConfig::new(0, Mode::Host),
        }
    }
}

/// What [`simulate_link`] reports.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SimLinkReport {
    /// Commands acknowledged (accepted or not).
    pub acked: u64,
    /// Commands that exhausted their tries.
    pub failed: u64,
    /// Transmissions used by acknowledged commands, in total.
    pub tries: u64,
    /// FEEDBACK frames the host received.
    pub feedback: u64,
    /// PHASE frames the host received.
    pub phases: u64,
    /// Session events of the host, with time (ms).
    pub host_events: Vec<(u64, Event)>,
    /// Final status of each robot.
    pub robots: Vec<RobotStatus>,
    /// The host's decoder counters.
    pub host_decoder: DecoderStats,
    /// Sequence gaps the host counted, per robot.
    pub gaps: Vec<u64>,
    /// Radio counters.
    pub radio: RadioStats,
    /// Telemetry samples (t_s, fish id, measured ν, θ_1) at the feedback rate.
    pub samples: Vec<(f64, u8, f64, f64)>,
}

/// Runs the link in simulated time (1 ms steps); logs to `log` if given:
/// `/link/rx` (packets the host decoded), `/fish_k/telemetry` (shoal.Telemetry)
/// and `/events` (foxglove.Log).
pub fn simulate_link<W: Write + Seek>(
    cfg: &SimLinkConfig,
    mut log: Option<&mut McapLogger<W>>,
) -> Result<SimLinkReport> {
    if cfg.fish == 0 || cfg.fish > 254 {
        return Err(Error::Parameter(format!(
            "fish = {} is outside 1..=254",
            cfg.fish
        )));
    }
    if !(cfg.duration_s.is_finite() && cfg.duration_s > 0.0 && cfg.duration_s <= 3600.0) {
        return Err(Error::Parameter(format!(
            "duration {} s is outside (0, 3600]",
            cfg.duration_s
        )));
    }
    for g in &cfg.schedule {
        SetGait::new(g.nu, g.x)?;
        if !(g.t_s.is_finite() && g.t_s >= 0.0) {
            return Err(Error::Parameter(format!(
                "schedule time {} is invalid",
                g.t_s
            )));
        }
    }
    if let Some(t) = cfg.host_silent_after_s
        && !(t.is_finite() && t >= 0.0)
    {
        return Err(Error::Parameter(format!(
            "host silent after {t} s is invalid (need a time >= 0)"
        )));
    }
    if cfg.radio.latency_ns > 60_000_000_000 {
        return Err(Error::Parameter(format!(
            "latency {} ns is above 60 s",
            cfg.radio.latency_ns
        )));
    }
    let mut radio = SimRadio::new(cfg.fish + 1, cfg.radio.clone())?;
    let mut hcfg = cfg.host.clone();
    hcfg.id = 0;
    hcfg.mode = Mode::Host;
    let mut host = Session::new(hcfg)?;
    let mut hdec = Decoder::new();
    let mut robots = Vec::with_capacity(cfg.fish);
    for k in 0..cfg.fish {
        let mut r = cfg.robot.clone();
        r.session.id = (k + 1) as u8;
        r.host = 0;
        robots.push(RobotFirmware::new(r)?);
    }
    let mut channels = Vec::new();
    let mut events_ch = None;
    if let Some(l) = log.as_deref_mut() {
        for k in 0..cfg.fish {
            channels.push(l.add_channel(
                &format!("/fish_{}/telemetry", k + 1),
                TELEMETRY_SCHEMA_NAME,
                &telemetry_schema(),
            )?);
        }
        events_ch = Some(l.add_foxglove_channel("/events", foxglove::Schema::Log)?);
    }
    let mut report = SimLinkReport::default();
    let mut schedule: Vec<GaitStep> = cfg.schedule.clone();
    schedule.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut next_cmd = 0;
    let steps = (cfg.duration_s * 1000.0).round() as u64;
    let silent_ms = cfg.host_silent_after_s.map(|s| (s * 1000.0).round() as u64);
    let sample_ms = if cfg.robot.feedback_hz > 0.0 {
        ((1000.0 / cfg.robot.feedback_hz).round() as u64).max(1)
    } else {
        100
    };
    let mut buf = [0u8; MAX_WIRE];
    let mut wire = Vec::new();
    for t in 0..=steps {
        let t_ns = t * 1_000_000;
        radio.advance(t_ns);
        let alive = silent_ms.is_none_or(|s| t < s);
        // Host.
        let rx = radio.recv(0);
        if alive {
            while next_cmd < schedule.len() && (schedule[next_cmd].t_s * 1000.0).round() as u64 <= t
            {
                let g = schedule[next_cmd];
                let m = Message::SetGait(SetGait::new(g.nu, g.x)?);
                for k in 0..cfg.fish {
                    host.send((k + 1) as u8, m, t);
                }
                next_cmd += 1;
            }
            for &b in &rx {
                if let Some(Ok(p)) = hdec.push(b) {
                    if let Some(l) = log.as_deref_mut() {
                        l.log_packet("/link/rx", t_ns, &p)?;
                    }
                    if let Some(app) = host.receive(&p, t) {
                        match app.message {
                            Message::Feedback(_) => report.feedback += 1,
                            Message::Phase(_) => report.phases += 1,
                            _ => {}
                        }
                    }
                }
            }
            host.set_heartbeat_fields(0, Default::default(), hdec.stats().errors());
            host.poll(t);
            while let Some(e) = host.pop_event() {
                match &e {
                    Event::Acked { tries, .. } => {
                        report.acked += 1;
                        report.tries += *tries as u64;
                    }
                    Event::CommandFailed { .. } => report.failed += 1,
                    _ => {}
                }
                if let (Some(l), Some(ch)) = (log.as_deref_mut(), events_ch) {
                    l.log(ch, t_ns, 2, "host", &format!("{e:?}"))?;
                }
                report.host_events.push((t, e));
            }
            while let Some(p) = host.pop_outgoing() {
                let n = p.encode(&mut buf)?;
                radio.send(0, &buf[..n], t_ns)?;
            }
        }
        // Robots.
        for (k, r) in robots.iter_mut().enumerate() {
            let before = r.mode();
            r.handle_bytes(&radio.recv(k + 1), t);
            r.tick(t);
            wire.clear();
            r.drain_wire(&mut wire);
            if !wire.is_empty() {
                radio.send(k + 1, &wire, t_ns)?;
            }
            if let (true, Some(l), Some(ch)) = (r.mode() != before, log.as_deref_mut(), events_ch) {
                let name = format!("fish_{}", k + 1);
                l.log(ch, t_ns, 3, &name, &format!("mode {}", r.mode().name()))?;
            }
            if t % sample_ms == 0 {
                let s = r.status();
                report
                    .samples
                    .push((t as f64 * 1e-3, (k + 1) as u8, s.nu, s.theta[0]));
                if let Some(l) = log.as_deref_mut() {
                    let st = r.cpg().state();
                    let tel = Telemetry {
                        timestamp: foxglove::Time::from_ns(t_ns),
                        fish: (k + 1) as u32,
                        mode: s.mode.name().to_string(),
                        phase: st.phi.to_vec(),
                        nu: s.nu,
                        x: st.x[0],
                        theta: s.theta.to_vec(),
                        cmd_nu: s.cmd_nu,
                        cmd_x: s.cmd_x,
                    };
                    l.write(channels[k], t_ns, &tel)?;
                }
            }
        }
    }
    report.robots = robots.iter().map(|r| r.status()).collect();
    report.host_decoder = *hdec.stats();
    report.gaps = (1..=cfg.fish)
        .map(|k| host.peer(k as u8).map_or(0, |p| p.gaps))
        .collect();
    report.radio = radio.stats();
    Ok(report)
}

/// Convenience: `simulate_link` without a log.
pub fn simulate_link_unlogged(cfg: &SimLinkConfig) -> Result<SimLinkReport> {
    simulate_link::<std::io::Cursor<Vec<u8>>>(cfg, None)
}
