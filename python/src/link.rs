//! Bindings of shoal-link (the radio protocol, thesis §2.1-2.2): encode and
//! decode frames, a streaming decoder, the bandwidth budget, a simulated link
//! (optionally logged to MCAP) and a host that talks to a robot over a serial
//! port or to a virtual robot on a pseudo-terminal pair. The fish's side of
//! the link, in the simulation and in the virtual robot, is shoal-fish's
//! on-board program (`shoal_fish::simulate`, `shoal_fish::serve`).
//!
//! Packets cross the boundary as dicts (the JSON form of
//! `shoal_link::json`), converted directly by pythonize (no JSON text).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use pyo3::prelude::*;
use pyo3::types::PyBytes;
use serde_json::{Value, json};

use shoal_fish::serve::{Snapshot, serve, set_rates};
use shoal_fish::simulate::{GaitStep, SimLinkConfig, SimulateError, simulate_link};
use shoal_fish::{FishConfig, FishController, SpeedTable, Status};
use shoal_link::host::Host;
use shoal_link::json::{packet_from_json, packet_to_json};
use shoal_link::mcap_log::McapLogger;
use shoal_link::radio::CancelHook;
use shoal_link::session::{Event, SessionConfig};
use shoal_link::transport::SerialTransport;
use shoal_link::{BudgetConfig, Decoder, DecoderStats, Error, MAX_WIRE, Mode, Packet, SPECS};

use crate::errors::{self, Kind};
use crate::interrupt;

/// Converts a link error into the `shoal.errors` hierarchy: frame errors are
/// `DecodeError`, I/O and time-outs `LinkError`, the rest `ParameterError`.
fn err(e: Error) -> PyErr {
    match e {
        Error::Io { .. } | Error::Timeout(_) | Error::Rejected(_) | Error::Mcap(_) => {
            errors::error(Kind::Link, e.to_string())
        }
        Error::Cobs
        | Error::TooLong { .. }
        | Error::TooShort { .. }
        | Error::BadVersion(_)
        | Error::UnknownMessage(_)
        | Error::BadLength { .. }
        | Error::Crc { .. }
        | Error::BadPayload { .. }
        | Error::TrailingBytes
        | Error::Incomplete => errors::error(Kind::Decode, e.to_string()),
        _ => errors::parameter(e.to_string()),
    }
}

/// A JSON value as Python objects (dicts, lists, ints, floats, strings),
/// built directly by pythonize.
fn to_py<'py>(py: Python<'py>, v: &Value) -> PyResult<Bound<'py, PyAny>> {
    pythonize::pythonize(py, v).map_err(|e| errors::parameter(e.to_string()))
}

/// Python objects (dicts, lists, tuples, numbers, strings) as a JSON value,
/// read directly by pythonize.
fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<Value> {
    pythonize::depythonize(obj).map_err(|e| errors::parameter(e.to_string()))
}

fn stats_json(s: &DecoderStats) -> Value {
    json!({"bytes": s.bytes, "frames": s.frames, "errors": s.errors(), "cobs": s.cobs,
           "too_long": s.too_long, "too_short": s.too_short, "bad_version": s.bad_version,
           "unknown_message": s.unknown_message, "bad_length": s.bad_length, "crc": s.crc,
           "bad_payload": s.bad_payload})
}

/// Converts a simulation error: bad settings and refused fish
/// configurations are `ParameterError`, the rest as [`err`].
fn sim_err(e: SimulateError) -> PyErr {
    match e {
        SimulateError::Link(e) => err(e),
        e => errors::parameter(e.to_string()),
    }
}

/// Mode changes kept per virtual robot: the first and the latest ones (a
/// robot commanded for days must not grow without bound).
const MAX_TRANSITIONS: usize = 4096;

/// What Python sees of one fish: the controller's status, its clock and
/// what a wrapper tracked (mode changes, when the host was last heard).
#[derive(Clone, Debug)]
struct RobotView {
    t_ms: u64,
    status: Status<f64>,
    host_last_heard_ms: Option<u64>,
    transitions: Vec<(u64, Mode)>,
}

impl RobotView {
    fn update(&mut self, snap: &Snapshot<f64>) {
        self.t_ms = snap.now_us / 1000;
        self.status = snap.status;
        self.host_last_heard_ms = snap.host_last_heard_us.map(|t| t / 1000);
    }

    fn push(&mut self, t_ms: u64, mode: Mode) {
        if self.transitions.len() >= MAX_TRANSITIONS {
            self.transitions.remove(1);
        }
        self.transitions.push((t_ms, mode));
    }

    fn json(&self) -> Value {
        let s = &self.status;
        json!({"t_ms": self.t_ms, "mode": s.mode.name(), "cmd_nu": s.cmd_nu, "cmd_x": s.cmd_x,
               "nu": s.nu, "theta": s.theta, "r": s.r, "host_link_up": s.host_link_up,
               "host_last_heard_ms": self.host_last_heard_ms, "commands": s.link.commands,
               "decoder": stats_json(&s.decoder),
               "transitions": self.transitions.iter().map(|(t, m)| json!([t, m.name()])).collect::<Vec<_>>()})
    }
}

fn event_json(e: &Event) -> Value {
    match e {
        Event::LinkUp { peer } => json!({"event": "link_up", "peer": peer}),
        Event::LinkLost { peer } => json!({"event": "link_lost", "peer": peer}),
        Event::Acked {
            peer,
            msg_id,
            seq,
            result,
            tries,
        } => json!({"event": "acked",
            "peer": peer, "msg_id": msg_id, "seq": seq, "result": result.name(), "tries": tries}),
        Event::CommandFailed {
            peer,
            msg_id,
            seq,
            tries,
        } => json!({"event": "command_failed",
            "peer": peer, "msg_id": msg_id, "seq": seq, "tries": tries}),
        Event::Superseded { peer, msg_id, seq } => json!({"event": "superseded",
            "peer": peer, "msg_id": msg_id, "seq": seq}),
        Event::TimeSync {
            peer,
            rtt_ms,
            offset_ms,
        } => json!({"event": "timesync",
            "peer": peer, "rtt_ms": rtt_ms, "offset_ms": offset_ms}),
        Event::PeerRestarted { peer, epoch } => json!({"event": "peer_restarted",
            "peer": peer, "epoch": epoch}),
    }
}

/// Parses hex text (whitespace, `:` and `-` separators and a `0x` prefix
/// allowed; shoal-link's `json::from_hex`, as `shoal link decode`).
#[pyfunction]
fn link_from_hex<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyBytes>> {
    let b = shoal_link::json::from_hex(text).map_err(err)?;
    Ok(PyBytes::new(py, &b))
}

/// Encodes a packet dict (`{"seq", "src", "dst", "flags", "epoch", "message":
/// {"type", ...}}`, SI units; header fields optional) into its wire bytes
/// (`0x00 | COBS(frame) | 0x00`).
#[pyfunction]
fn link_encode<'py>(py: Python<'py>, packet: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyBytes>> {
    let p = packet_from_json(&from_py(packet)?).map_err(err)?;
    let mut buf = [0u8; MAX_WIRE];
    let n = p.encode(&mut buf).map_err(err)?;
    Ok(PyBytes::new(py, &buf[..n]))
}

/// Decodes exactly one frame (delimiters optional) into a packet dict.
#[pyfunction]
fn link_decode<'py>(py: Python<'py>, data: &[u8]) -> PyResult<Bound<'py, PyAny>> {
    let p = Packet::decode_wire(data).map_err(err)?;
    to_py(py, &packet_to_json(&p))
}

/// The message table: id, name, payload and wire length, CRC_EXTRA, definition.
#[pyfunction]
fn link_message_specs(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    let v: Vec<Value> = SPECS
        .iter()
        .map(|s| {
            json!({"id": s.id, "name": s.name, "payload_len": s.len,
                   "wire_len": shoal_link::frame::wire_len(s.len), "crc_extra": s.crc_extra,
                   "definition": s.definition, "command": s.command})
        })
        .collect();
    to_py(py, &Value::Array(v))
}

/// Seed of `link_simulate` when not given.
const LINK_SIMULATE_SEED: u64 = 1;

/// The phase-broadcast budget of a shared channel (8N1); utilization and
/// heartbeat rate default to `BudgetConfig::new`'s (1, 1 Hz).
#[pyfunction]
#[pyo3(signature = (baud, fish, utilization = None, heartbeat_hz = None))]
fn link_budget(
    py: Python<'_>,
    baud: u32,
    fish: u32,
    utilization: Option<f64>,
    heartbeat_hz: Option<f64>,
) -> PyResult<Bound<'_, PyAny>> {
    let mut c = BudgetConfig::new(baud, fish);
    if let Some(v) = utilization {
        c.utilization = v;
    }
    if let Some(v) = heartbeat_hz {
        c.heartbeat_hz = v;
    }
    let b = shoal_link::budget(&c).map_err(err)?;
    to_py(
        py,
        &json!({"bytes_per_s": b.bytes_per_s, "phase_frame_bytes": b.phase_frame_bytes,
                "heartbeat_frame_bytes": b.heartbeat_frame_bytes,
                "heartbeat_bytes_per_s": b.heartbeat_bytes_per_s,
                "phase_bytes_per_s": b.phase_bytes_per_s, "max_phase_hz": b.max_phase_hz,
                "max_phase_hz_no_heartbeat": b.max_phase_hz_no_heartbeat}),
    )
}

/// Runs a host and `fish` robots (shoal-fish's on-board program at 50 Hz) on
/// the simulated radio in simulated time; logs to an MCAP file if
/// `mcap_path` is given. Returns a summary dict. What is not given keeps
/// `SimLinkConfig::new`'s defaults (shoal-fish): seed 1, one command at
/// 0.5 s (1 Hz, X = 0), 9600 baud, a perfect radio, the robot's feedback
/// and phase rates (10 Hz, 4 Hz).
#[pyfunction]
#[pyo3(signature = (fish, duration, seed = None, schedule = None, *, baud = None, loss = None,
    ber = None, latency_ms = None, host_silent_after = None, feedback_hz = None, phase_hz = None,
    mcap_path = None))]
#[allow(clippy::too_many_arguments)]
fn link_simulate(
    py: Python<'_>,
    fish: usize,
    duration: f64,
    seed: Option<u64>,
    schedule: Option<Vec<(f64, f64, f64)>>,
    baud: Option<u32>,
    loss: Option<f64>,
    ber: Option<f64>,
    latency_ms: Option<f64>,
    host_silent_after: Option<f64>,
    feedback_hz: Option<f64>,
    phase_hz: Option<f64>,
    mcap_path: Option<String>,
) -> PyResult<Bound<'_, PyAny>> {
    if let Some(latency_ms) = latency_ms
        && !(latency_ms.is_finite() && latency_ms >= 0.0)
    {
        return Err(errors::parameter(format!(
            "latency_ms = {latency_ms} is invalid"
        )));
    }
    let mut c = SimLinkConfig::new(fish, duration, seed.unwrap_or(LINK_SIMULATE_SEED));
    if let Some(v) = baud {
        c.radio.baud = v;
    }
    if let Some(v) = loss {
        c.radio.loss = v;
    }
    if let Some(v) = ber {
        c.radio.bit_error_rate = v;
    }
    if let Some(v) = latency_ms {
        c.radio.latency_ns = (v * 1e6) as u64;
    }
    if let Some(steps) = schedule {
        c.schedule = steps
            .into_iter()
            .map(|(t_s, nu, x)| GaitStep { t_s, nu, x })
            .collect();
    }
    c.host_silent_after_s = host_silent_after;
    // A rate not given is the robot's own (its period; 0 = off).
    let hz = |period_us: u32| {
        if period_us == 0 {
            0.0
        } else {
            1e6 / f64::from(period_us)
        }
    };
    let feedback_hz = feedback_hz.unwrap_or(hz(c.robot.feedback_period_us));
    let phase_hz = phase_hz.unwrap_or(hz(c.robot.phase_period_us));
    let control_hz = 1e6 / f64::from(c.robot.control_period_us);
    set_rates(&mut c.robot, control_hz, feedback_hz, phase_hz)
        .map_err(|e| errors::parameter(e.to_string()))?;
    let r = interrupt::run(py, move |cancel| -> Result<_, SimulateError> {
        c.radio.cancel = CancelHook::new(cancel.clone());
        match &mcap_path {
            Some(p) => {
                let mut l = McapLogger::create(p)?;
                let r = simulate_link(&c, Some(&mut l))?;
                l.finish()?;
                Ok(r)
            }
            None => simulate_link::<std::io::Cursor<Vec<u8>>>(&c, None),
        }
    })?
    .map_err(sim_err)?;
    to_py(
        py,
        &json!({
            "acked": r.acked, "failed": r.failed, "tries": r.tries, "feedback": r.feedback,
            "phases": r.phases, "gaps": r.gaps, "host_decoder": stats_json(&r.host_decoder),
            "radio": {"writes": r.radio.writes, "bytes_sent": r.radio.bytes_sent,
                      "bytes_delivered": r.radio.bytes_delivered, "lost": r.radio.lost,
                      "bits_flipped": r.radio.bits_flipped},
            "robots": r.robots.iter().map(|f| RobotView {
                t_ms: f.status.t_us / 1000,
                status: f.status,
                host_last_heard_ms: f.host_last_heard_ms,
                transitions: f.transitions.clone(),
            }.json()).collect::<Vec<_>>(),
            "events": r.host_events.iter().map(|(t, e)| { let mut v = event_json(e); v["t_ms"] = json!(t); v }).collect::<Vec<_>>(),
            "samples": r.samples.iter().map(|s| json!([s.0, s.1, s.2, s.3])).collect::<Vec<_>>(),
        }),
    )
}

/// A streaming decoder: feed bytes in any chunking, get packet dicts back.
#[pyclass(module = "shoal._shoal")]
struct LinkDecoder {
    inner: Mutex<Decoder>,
}

#[pymethods]
impl LinkDecoder {
    #[new]
    fn new() -> Self {
        LinkDecoder {
            inner: Mutex::new(Decoder::new()),
        }
    }

    /// Feeds bytes; returns the packets completed by them (drops are counted).
    fn feed<'py>(&self, py: Python<'py>, data: &[u8]) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let mut d = self
            .inner
            .lock()
            .map_err(|_| errors::parameter("decoder poisoned"))?;
        let packets: Vec<Value> = d.feed(data).flatten().map(|p| packet_to_json(&p)).collect();
        packets.iter().map(|v| to_py(py, v)).collect()
    }

    /// The counters (frames, errors by kind, bytes).
    fn stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let d = self
            .inner
            .lock()
            .map_err(|_| errors::parameter("decoder poisoned"))?;
        to_py(py, &stats_json(d.stats()))
    }

    /// Forgets a partial frame.
    fn reset(&self) -> PyResult<()> {
        let mut d = self
            .inner
            .lock()
            .map_err(|_| errors::parameter("decoder poisoned"))?;
        d.reset();
        Ok(())
    }
}

/// A fish controller served on one end of a pseudo-terminal pair by a
/// background thread (`shoal_fish::serve`, what `shoal robot` runs).
struct VirtualRobot {
    stop: Arc<AtomicBool>,
    view: Arc<Mutex<RobotView>>,
    thread: Option<JoinHandle<RobotView>>,
}

/// Locks a view whatever a panicking holder left (it is plain data).
fn lock(view: &Mutex<RobotView>) -> std::sync::MutexGuard<'_, RobotView> {
    view.lock().unwrap_or_else(|e| e.into_inner())
}

/// A millisecond setting from Python as the fish's `u32`.
fn ms_u32(name: &str, v: u64) -> PyResult<u32> {
    u32::try_from(v)
        .map_err(|_| errors::parameter(format!("{name} = {v} is above {} ms", u32::MAX)))
}

/// The host end of a serial link to robots (heartbeats, acknowledged and
/// retried commands, telemetry). Every call pumps the port; call `pump` or
/// `recv` regularly, or robots will see a silent host.
#[pyclass(module = "shoal._shoal")]
struct LinkHost {
    host: Mutex<Option<Host<SerialTransport>>>,
    robot: Mutex<Option<VirtualRobot>>,
}

/// Host session settings; the session epoch is `epoch` if given, else drawn
/// at random (a real host: robots then recognise a restarted host at once).
fn host_config(
    id: u8,
    heartbeat_ms: u64,
    link_timeout_ms: u64,
    ack_timeout_ms: u64,
    max_tries: u32,
    epoch: Option<u8>,
) -> SessionConfig {
    let mut c = SessionConfig::new(id, Mode::Host);
    c.heartbeat_ms = heartbeat_ms;
    c.link_timeout_ms = link_timeout_ms;
    c.ack_timeout_ms = ack_timeout_ms;
    c.max_tries = max_tries;
    match epoch {
        Some(e) => c.epoch = e,
        None => c = c.with_random_epoch(),
    }
    c
}

/// Checks an optional session epoch from Python (0..=255).
fn epoch_arg(epoch: Option<i64>) -> PyResult<Option<u8>> {
    epoch
        .map(|e| {
            u8::try_from(e)
                .map_err(|_| errors::parameter(format!("epoch = {e} is outside [0, 255]")))
        })
        .transpose()
}

fn secs(t: f64) -> PyResult<Duration> {
    if !(0.0..1e6).contains(&t) {
        return Err(errors::parameter(format!("timeout {t} s is invalid")));
    }
    Ok(Duration::from_secs_f64(t))
}

impl LinkHost {
    fn with<R: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut Host<SerialTransport>) -> Result<R, Error> + Send,
    ) -> PyResult<R> {
        py.detach(|| {
            let mut g = self
                .host
                .lock()
                .map_err(|_| Error::Parameter("host poisoned".into()))?;
            match g.as_mut() {
                Some(h) => f(h),
                None => Err(Error::Io {
                    kind: std::io::ErrorKind::NotConnected,
                    message: "the host is closed".into(),
                }),
            }
        })
        .map_err(err)
    }
}

#[pymethods]
impl LinkHost {
    /// Opens a serial port (8N1) as host `id`. `epoch` is the session epoch
    /// sent in every frame (0..=255); None draws a random one.
    #[new]
    #[pyo3(signature = (port, baud = 115_200, id = 0, heartbeat_ms = 1000, link_timeout_ms = 4500,
        ack_timeout_ms = 300, max_tries = 4, epoch = None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        port: &str,
        baud: u32,
        id: u8,
        heartbeat_ms: u64,
        link_timeout_ms: u64,
        ack_timeout_ms: u64,
        max_tries: u32,
        epoch: Option<i64>,
    ) -> PyResult<Self> {
        let epoch = epoch_arg(epoch)?;
        let t = SerialTransport::open(port, baud, Duration::from_millis(100)).map_err(err)?;
        let h = Host::with_config(
            t,
            host_config(
                id,
                heartbeat_ms,
                link_timeout_ms,
                ack_timeout_ms,
                max_tries,
                epoch,
            ),
        )
        .map_err(err)?;
        Ok(LinkHost {
            host: Mutex::new(Some(h)),
            robot: Mutex::new(None),
        })
    }

    /// A host connected through a pseudo-terminal pair to a virtual robot
    /// (shoal-fish's on-board program, served in real time by a background
    /// thread as `shoal robot` serves it on a port): for tests and demos.
    /// `epoch` is the host's session epoch (None: random); the robot draws
    /// its own at random.
    #[staticmethod]
    #[pyo3(signature = (robot_id = 1, heartbeat_ms = 200, link_timeout_ms = 3000,
        ack_timeout_ms = 500, max_tries = 20, control_hz = 50.0, feedback_hz = 10.0, phase_hz = 4.0,
        epoch = None))]
    #[allow(clippy::too_many_arguments)]
    fn virtual_robot(
        robot_id: u8,
        heartbeat_ms: u64,
        link_timeout_ms: u64,
        ack_timeout_ms: u64,
        max_tries: u32,
        control_hz: f64,
        feedback_hz: f64,
        phase_hz: f64,
        epoch: Option<i64>,
    ) -> PyResult<Self> {
        if robot_id == 0 || robot_id == 255 {
            return Err(errors::parameter(
                "robot_id must be in 1..=254 (the host is 0)",
            ));
        }
        let epoch = epoch_arg(epoch)?;
        let hcfg = host_config(
            0,
            heartbeat_ms,
            link_timeout_ms,
            ack_timeout_ms,
            max_tries,
            epoch,
        );
        hcfg.validate().map_err(err)?;
        let mut rcfg = FishConfig::new(robot_id);
        rcfg.host = 0;
        rcfg.epoch = SessionConfig::random_epoch();
        rcfg.heartbeat_ms = ms_u32("heartbeat_ms", heartbeat_ms)?;
        rcfg.link_timeout_ms = ms_u32("link_timeout_ms", link_timeout_ms)?;
        set_rates(&mut rcfg, control_hz, feedback_hz, phase_hz)
            .map_err(|e| errors::parameter(e.to_string()))?;
        // Checked before spawning.
        let mut fish = FishController::<f64>::new(rcfg, SpeedTable::thesis())
            .map_err(|e| errors::parameter(e.to_string()))?;
        let (master, slave) = serialport::TTYPort::pair().map_err(|e| err(e.into()))?;
        let stop = Arc::new(AtomicBool::new(false));
        let view = Arc::new(Mutex::new(RobotView {
            t_ms: 0,
            status: fish.status(),
            host_last_heard_ms: None,
            transitions: Vec::new(),
        }));
        let thread = {
            let (stop, view) = (stop.clone(), view.clone());
            std::thread::spawn(move || {
                let (v1, v2) = (view.clone(), view.clone());
                let end = serve(
                    SerialTransport::from_port(Box::new(slave)),
                    &mut fish,
                    &stop,
                    move |t, m| lock(&v1).push(t, m),
                    move |snap| lock(&v2).update(snap),
                );
                let mut g = lock(&view);
                g.update(&end);
                g.clone()
            })
        };
        let h =
            Host::with_config(SerialTransport::from_port(Box::new(master)), hcfg).map_err(err)?;
        Ok(LinkHost {
            host: Mutex::new(Some(h)),
            robot: Mutex::new(Some(VirtualRobot {
                stop,
                view,
                thread: Some(thread),
            })),
        })
    }

    /// SET_GAIT (ν Hz, X rad) to `robot`, waiting for its ACK.
    fn set_gait(&self, py: Python<'_>, robot: u8, nu: f64, x: f64) -> PyResult<()> {
        self.with(py, |h| h.set_gait(robot, nu, x))
    }

    /// SET_CPG to `robot`, waiting for its ACK.
    fn set_cpg(
        &self,
        py: Python<'_>,
        robot: u8,
        nu: f64,
        r: [f64; 3],
        bias: [f64; 2],
        x: [f64; 3],
    ) -> PyResult<()> {
        self.with(py, |h| h.set_cpg(robot, nu, r, bias, x))
    }

    /// STOP to `robot`, waiting for its ACK.
    fn stop(&self, py: Python<'_>, robot: u8) -> PyResult<()> {
        self.with(py, |h| h.stop(robot))
    }

    /// Any command (a message dict) to `robot`, waiting for its ACK.
    fn command(&self, py: Python<'_>, robot: u8, message: &Bound<'_, PyAny>) -> PyResult<()> {
        let m = shoal_link::json::message_from_json(&from_py(message)?).map_err(err)?;
        self.with(py, |h| h.command(robot, m))
    }

    /// Time sync: (round trip, offset robot minus host), both ms.
    #[pyo3(signature = (robot, timeout = 5.0))]
    fn timesync(&self, py: Python<'_>, robot: u8, timeout: f64) -> PyResult<(f64, f64)> {
        let t = secs(timeout)?;
        self.with(py, |h| h.timesync(robot, t))
    }

    /// Sends what is due and reads for at most `timeout` seconds.
    #[pyo3(signature = (timeout = 0.05))]
    fn pump(&self, py: Python<'_>, timeout: f64) -> PyResult<()> {
        let t = secs(timeout)?;
        self.with(py, |h| h.pump(t))
    }

    /// The next packet (dict) for the application, or None after `timeout` s.
    #[pyo3(signature = (timeout = 1.0))]
    fn recv<'py>(&self, py: Python<'py>, timeout: f64) -> PyResult<Option<Bound<'py, PyAny>>> {
        let t = secs(timeout)?;
        let p = self.with(py, |h| h.recv(t))?;
        p.map(|p| to_py(py, &packet_to_json(&p))).transpose()
    }

    /// Session events so far (link up/lost, acks, time sync, peer restarts)
    /// as dicts.
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let evs = self.with(py, |h| {
            Ok(std::iter::from_fn(|| h.pop_event()).collect::<Vec<_>>())
        })?;
        evs.iter().map(|e| to_py(py, &event_json(e))).collect()
    }

    /// Whether `robot`'s link is up.
    fn link_up(&self, py: Python<'_>, robot: u8) -> PyResult<bool> {
        self.with(py, |h| Ok(h.session().link_up(robot)))
    }

    /// The host decoder's counters.
    fn decoder_stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.with(py, |h| Ok(*h.decoder_stats()))?;
        to_py(py, &stats_json(&s))
    }

    /// Closes the host's port (as if the host process died). A virtual robot
    /// keeps running and falls back to its safe state after the link time-out.
    fn close(&self) -> PyResult<()> {
        let mut g = self
            .host
            .lock()
            .map_err(|_| errors::parameter("host poisoned"))?;
        *g = None;
        Ok(())
    }

    /// Whether the host's port is open.
    fn is_open(&self) -> PyResult<bool> {
        Ok(self
            .host
            .lock()
            .map_err(|_| errors::parameter("host poisoned"))?
            .is_some())
    }

    /// The virtual robot's status dict (mode, measured ν, θ, ...), or None if
    /// this host is not connected to a virtual robot.
    fn robot_status<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let g = self
            .robot
            .lock()
            .map_err(|_| errors::parameter("robot poisoned"))?;
        match g.as_ref() {
            None => Ok(None),
            Some(r) => {
                let v = lock(&r.view).json();
                to_py(py, &v).map(Some)
            }
        }
    }

    /// Stops the virtual robot's thread and returns its final status.
    fn stop_robot<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        let mut g = self
            .robot
            .lock()
            .map_err(|_| errors::parameter("robot poisoned"))?;
        let Some(mut r) = g.take() else {
            return Ok(None);
        };
        r.stop.store(true, Ordering::Relaxed);
        let handle = r.thread.take();
        let end = py.detach(move || handle.map(|h| h.join()));
        match end {
            Some(Ok(v)) => to_py(py, &v.json()).map(Some),
            _ => Err(errors::error(
                Kind::Link,
                "the virtual robot thread panicked",
            )),
        }
    }
}

impl Drop for LinkHost {
    fn drop(&mut self) {
        let robot = self.robot.lock().ok().and_then(|mut g| g.take());
        if let Some(mut r) = robot {
            r.stop.store(true, Ordering::Relaxed);
            if let Some(h) = r.thread.take() {
                let _ = h.join();
            }
        }
    }
}

/// Registers the link bindings.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("LINK_MESSAGE_TYPES", shoal_link::json::TYPE_NAMES.to_vec())?;
    m.add_function(wrap_pyfunction!(link_from_hex, m)?)?;
    m.add_function(wrap_pyfunction!(link_encode, m)?)?;
    m.add_function(wrap_pyfunction!(link_decode, m)?)?;
    m.add_function(wrap_pyfunction!(link_message_specs, m)?)?;
    m.add_function(wrap_pyfunction!(link_budget, m)?)?;
    m.add_function(wrap_pyfunction!(link_simulate, m)?)?;
    m.add_class::<LinkDecoder>()?;
    m.add_class::<LinkHost>()?;
    Ok(())
}
