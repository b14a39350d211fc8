//! A whole link in simulated time (std): one host (`shoal_link::session`)
//! and `n` fish running [`FishController`] on a `shoal_link::radio::SimRadio`,
//! with an optional MCAP log.
//!
//! Everything runs on one simulated clock (1 ms steps), deterministically
//! from the radio's seed; every fish ticks every millisecond and steps its
//! CPG at its own control period. This is the simulation behind
//! `shoal link simulate` and Python's `shoal.link.simulate`, and the
//! template for coupling simulated fish through the radio.

use std::io::{Seek, Write};

use shoal_cpg::SpeedTable;
use shoal_link::mcap_log::foxglove::messages::Log;
use shoal_link::mcap_log::{McapLogger, TELEMETRY_SCHEMA_NAME, Telemetry, Time};
use shoal_link::radio::{RadioConfig, RadioStats, SimRadio};
use shoal_link::session::{Event, Session, SessionConfig};
use shoal_link::{Decoder, DecoderStats, MAX_WIRE, Message, Mode, SetGait};

use crate::serve::host_frames_seen;
use crate::{FishConfig, FishController, OUTBOX, Status};

/// Errors of [`simulate_link`]: a bad setting, the link or the fish.
#[derive(Debug, thiserror::Error)]
pub enum SimulateError {
    /// A setting of [`SimLinkConfig`] is outside its range.
    #[error("{0}")]
    Parameter(String),
    /// The link (radio, session, log) refused something.
    #[error("link: {0}")]
    Link(#[from] shoal_link::Error),
    /// A fish's configuration was refused.
    #[error("fish: {0}")]
    Fish(#[from] crate::FishError),
}

/// One scheduled command of the host.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitStep {
    /// When the host sends it (s).
    pub t_s: f64,
    /// Frequency nu (Hz).
    pub nu: f64,
    /// Direction offset X (rad).
    pub x: f64,
}

/// Inputs of [`simulate_link`].
#[derive(Clone, Debug, PartialEq)]
pub struct SimLinkConfig {
    /// Number of fish (ids 1..=fish), 1..=254.
    pub fish: usize,
    /// Simulated duration (s), in (0, 3600].
    pub duration_s: f64,
    /// The radio.
    pub radio: RadioConfig,
    /// The host's gait commands, sent to every fish.
    pub schedule: Vec<GaitStep>,
    /// If set, the host goes silent (crashes) at this time (s).
    pub host_silent_after_s: Option<f64>,
    /// Fish settings, the same for every fish except that fish `k` (1-based)
    /// gets id `k`, host 0 and epoch `robot.epoch + k - 1` (wrapping).
    pub robot: FishConfig<f64>,
    /// Host session settings (id 0).
    pub host: SessionConfig,
}

impl SimLinkConfig {
    /// `fish` fish at 9600 baud (seeded), 1 Hz straight ahead from t = 0.5 s;
    /// the fish have [`FishConfig::new`]'s rates (50 Hz control, 10 Hz
    /// FEEDBACK, 4 Hz PHASE) and the host [`SessionConfig::new`]'s, epoch 0.
    pub fn new(fish: usize, duration_s: f64, seed: u64) -> Self {
        let robot = FishConfig::new(1);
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
            robot,
            host: SessionConfig::new(0, Mode::Host),
        }
    }
}

/// The final state of one fish in a [`SimLinkReport`].
#[derive(Clone, Debug, PartialEq)]
pub struct FishReport {
    /// The controller's status at the end.
    pub status: Status<f64>,
    /// Mode changes: (t_ms, mode), starting with (0, idle).
    pub transitions: Vec<(u64, Mode)>,
    /// Simulated time the fish last received a frame from the host (new,
    /// late or duplicate: what its link time-out counts from), if ever (ms).
    pub host_last_heard_ms: Option<u64>,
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
    /// Final state of each fish.
    pub robots: Vec<FishReport>,
    /// The host's decoder counters.
    pub host_decoder: DecoderStats,
    /// Sequence gaps the host counted, per fish.
    pub gaps: Vec<u64>,
    /// Radio counters.
    pub radio: RadioStats,
    /// Telemetry samples (t_s, fish id, measured nu, theta_1) at the
    /// feedback period (every 100 ms without feedback).
    pub samples: Vec<(f64, u8, f64, f64)>,
}

fn check(cfg: &SimLinkConfig) -> Result<(), SimulateError> {
    let bad = |s: String| Err(SimulateError::Parameter(s));
    if cfg.fish == 0 || cfg.fish > 254 {
        return bad(format!("fish = {} is outside 1..=254", cfg.fish));
    }
    if !(cfg.duration_s.is_finite() && cfg.duration_s > 0.0 && cfg.duration_s <= 3600.0) {
        return bad(format!(
            "duration {} s is outside (0, 3600]",
            cfg.duration_s
        ));
    }
    for g in &cfg.schedule {
        SetGait::new(g.nu, g.x)?;
        if !(g.t_s.is_finite() && g.t_s >= 0.0) {
            return bad(format!("schedule time {} is invalid", g.t_s));
        }
    }
    if let Some(t) = cfg.host_silent_after_s
        && !(t.is_finite() && t >= 0.0)
    {
        return bad(format!(
            "host silent after {t} s is invalid (need a time >= 0)"
        ));
    }
    if cfg.radio.latency_ns > 60_000_000_000 {
        return bad(format!("latency {} ns is above 60 s", cfg.radio.latency_ns));
    }
    Ok(())
}

/// Runs the link in simulated time (1 ms steps); logs to `log` if given:
/// `/link/rx` (packets the host decoded), `/fish_k/telemetry`
/// (shoal.Telemetry) and `/events` (foxglove.Log: the host's session events
/// and the fish's mode changes, `mode safe`).
///
/// Each millisecond the radio delivers what is due, the host (while alive)
/// sends the scheduled commands, processes what it received and sends
/// heartbeats and retries, then every fish ticks with the bytes it received.
pub fn simulate_link<W: Write + Seek + Send + 'static>(
    cfg: &SimLinkConfig,
    mut log: Option<&mut McapLogger<W>>,
) -> Result<SimLinkReport, SimulateError> {
    check(cfg)?;
    let mut radio = SimRadio::new(cfg.fish + 1, cfg.radio.clone())?;
    let mut hcfg = cfg.host.clone();
    hcfg.id = 0;
    hcfg.mode = Mode::Host;
    let mut host = Session::new(hcfg)?;
    let mut hdec = Decoder::new();
    let mut fish: Vec<FishController<f64>> = Vec::with_capacity(cfg.fish);
    for k in 0..cfg.fish {
        let mut r = cfg.robot;
        r.id = (k + 1) as u8;
        r.host = 0;
        r.epoch = r.epoch.wrapping_add(k as u8);
        fish.push(FishController::new(r, SpeedTable::thesis())?);
    }
    let mut channels = Vec::new();
    let mut events_ch = None;
    if let Some(l) = log.as_deref_mut() {
        for k in 0..cfg.fish {
            channels.push(l.json_channel::<Telemetry>(
                &format!("/fish_{}/telemetry", k + 1),
                TELEMETRY_SCHEMA_NAME,
            ));
        }
        events_ch = Some(l.channel::<Log>("/events"));
    }
    let mut report = SimLinkReport::default();
    let mut transitions: Vec<Vec<(u64, Mode)>> = fish.iter().map(|f| vec![(0, f.mode())]).collect();
    let mut heard: Vec<Option<u64>> = vec![None; cfg.fish];
    let mut seen: Vec<u64> = fish.iter().map(|f| host_frames_seen(&f.status())).collect();
    let mut schedule: Vec<GaitStep> = cfg.schedule.clone();
    schedule.sort_by(|a, b| a.t_s.total_cmp(&b.t_s));
    let mut next_cmd = 0;
    let steps = (cfg.duration_s * 1000.0).round() as u64;
    let silent_ms = cfg.host_silent_after_s.map(|s| (s * 1000.0).round() as u64);
    let sample_ms = match u64::from(cfg.robot.feedback_period_us) / 1000 {
        0 => 100,
        ms => ms,
    };
    let mut buf = [0u8; MAX_WIRE];
    let mut tx = vec![0u8; OUTBOX * MAX_WIRE];
    for t in 0..=steps {
        let t_ns = t * 1_000_000;
        radio.advance(t_ns);
        let alive = silent_ms.is_none_or(|s| t < s);
        // Host (a dead host's radio receives, but nobody listens).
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
                        report.tries += u64::from(*tries);
                    }
                    Event::CommandFailed { .. } => report.failed += 1,
                    _ => {}
                }
                if let (Some(l), Some(ch)) = (log.as_deref_mut(), &events_ch) {
                    l.log_text(ch, t_ns, 2, "host", &format!("{e:?}"));
                }
                report.host_events.push((t, e));
            }
            while let Some(p) = host.pop_outgoing() {
                let n = p.encode(&mut buf)?;
                radio.send(0, &buf[..n], t_ns)?;
            }
        }
        // Fish.
        let sample = t % sample_ms == 0;
        for (k, f) in fish.iter_mut().enumerate() {
            let before = f.mode();
            let rx = radio.recv(k + 1);
            let out = f.tick(t * 1000, &rx, &mut tx);
            if out.tx_len > 0 {
                radio.send(k + 1, &tx[..out.tx_len], t_ns)?;
            }
            let mode = f.mode();
            // The full status only when something can have changed in it
            // that the report needs (it costs three sines).
            if !(rx.is_empty() && mode == before && !sample) {
                let s = f.status();
                let frames = host_frames_seen(&s);
                if frames != seen[k] {
                    seen[k] = frames;
                    heard[k] = Some(t);
                }
                if mode != before {
                    transitions[k].push((t, mode));
                    if let (Some(l), Some(ch)) = (log.as_deref_mut(), &events_ch) {
                        let name = format!("fish_{}", k + 1);
                        l.log_text(ch, t_ns, 3, &name, &format!("mode {}", mode.name()));
                    }
                }
                if sample {
                    report
                        .samples
                        .push((t as f64 * 1e-3, (k + 1) as u8, s.nu, s.theta[0]));
                    if let Some(l) = log.as_deref_mut() {
                        let st = shoal_cpg::Cpg::state(f.cpg());
                        let tel = Telemetry {
                            timestamp: Time::from_ns(t_ns),
                            fish: (k + 1) as u32,
                            mode: s.mode.name().to_string(),
                            phase: st.phi.to_vec(),
                            nu: s.nu,
                            x: st.x[0],
                            theta: s.theta.to_vec(),
                            cmd_nu: s.cmd_nu,
                            cmd_x: s.cmd_x,
                        };
                        if let Some(ch) = channels.get(k) {
                            l.log(ch, t_ns, &tel);
                        }
                    }
                }
            }
        }
    }
    report.robots = fish
        .iter()
        .zip(transitions)
        .zip(heard)
        .map(|((f, transitions), heard)| FishReport {
            status: f.status(),
            transitions,
            host_last_heard_ms: heard,
        })
        .collect();
    report.host_decoder = *hdec.stats();
    report.gaps = (1..=cfg.fish)
        .map(|k| host.peer(k as u8).map_or(0, |p| p.gaps))
        .collect();
    report.radio = radio.stats();
    Ok(report)
}

/// Convenience: [`simulate_link`] without a log.
pub fn simulate_link_unlogged(cfg: &SimLinkConfig) -> Result<SimLinkReport, SimulateError> {
    simulate_link::<std::io::Cursor<Vec<u8>>>(cfg, None)
}
