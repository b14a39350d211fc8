//! Bindings of shoal-control: scenario files and the host's controllers,
//! stepped from Python on camera frames given as dicts (commands and
//! events come back as dicts) and the real-time loop against a UDP pose
//! feed (or an MCAP replay) and the serial radio, as `shoal control`,
//! running either a scenario's Rust controller or a controller written in
//! Python (`PyHostController`, called under the GIL each cycle).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyList, PyTuple};

use shoal_control::log::ControlLog;
use shoal_control::poses::{McapReplay, PoseFeedConfig, PoseSource, ReplaySpeed, UdpPoses};
use shoal_control::radio::{DryRadio, LinkRadio, Radio, RadioConfig};
use shoal_control::rt::{ControlIoError, LoopConfig, LoopReport};
use shoal_control::steer::{MAX_NU, MAX_X, MIN_NU};
use shoal_control::{
    Addressed, BuiltController, Command, ControlError, Controller, Event, FishLink, Frame,
    LoopSpec, Observation, Pose, Progress, Scenario, Telemetry,
};

use crate::errors::{self, Kind};

/// Maps a scenario error: a value out of range (validation) is a
/// `ParameterError`, anything else (malformed TOML, unknown keys, an
/// unreadable file) a `ParseError`; both keep the `file:line:column:`
/// message.
fn scenario_err(e: ControlError) -> PyErr {
    let kind = match &e {
        ControlError::Invalid { .. } => Kind::Parameter,
        ControlError::Scenario { reason, .. } if reason.starts_with("invalid `") => Kind::Parameter,
        _ => Kind::Parse,
    };
    errors::error(kind, e.to_string())
}

/// A `ParameterError` about the frame's field `path`.
fn bad(path: &str, reason: impl std::fmt::Display) -> PyErr {
    errors::parameter(format!("invalid frame `{path}`: {reason}"))
}

/// `obj` as a dict whose keys are all in `allowed`.
fn dict<'a, 'py>(
    obj: &'a Bound<'py, PyAny>,
    path: &str,
    allowed: &[&str],
) -> PyResult<&'a Bound<'py, PyDict>> {
    let d = obj
        .cast::<PyDict>()
        .map_err(|_| bad(path, "must be a dict"))?;
    for (k, _) in d.iter() {
        let ok = k
            .extract::<String>()
            .is_ok_and(|k| allowed.contains(&k.as_str()));
        if !ok {
            return Err(bad(
                path,
                format!("unknown key {k} (expected one of {allowed:?})"),
            ));
        }
    }
    Ok(d)
}

/// The value of `key` in `d` (an error naming `path.key` if missing).
fn required<'py>(d: &Bound<'py, PyDict>, path: &str, key: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(key)?
        .ok_or_else(|| bad(&format!("{path}.{key}"), "is missing"))
}

/// A finite number at `path`.
fn number(v: &Bound<'_, PyAny>, path: &str) -> PyResult<f64> {
    let x: f64 = v
        .extract()
        .map_err(|_| bad(path, format!("must be a number, got {}", type_name(v))))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(bad(path, format!("must be finite, got {x}")))
    }
}

fn type_name(v: &Bound<'_, PyAny>) -> String {
    v.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// A pose (`x`, `y`, `heading`) from `d`.
fn pose(d: &Bound<'_, PyDict>, path: &str) -> PyResult<Pose> {
    let get = |k: &str| number(&required(d, path, k)?, &format!("{path}.{k}"));
    Ok(Pose {
        x: get("x")?,
        y: get("y")?,
        heading: get("heading")?,
    })
}

/// Converts and validates a frame dict (see `Controller.step`).
fn frame(obj: &Bound<'_, PyAny>) -> PyResult<Frame> {
    let d = dict(obj, "frame", &["t_us", "fish", "obstacle"])?;
    let t = required(d, "frame", "t_us")?;
    let t_us: u64 = t.extract().map_err(|_| {
        bad(
            "frame.t_us",
            format!("must be an integer >= 0 (µs), got {t}"),
        )
    })?;
    let list = required(d, "frame", "fish")?;
    let list = list
        .cast::<PyList>()
        .map_err(|_| bad("frame.fish", "must be a list of dicts"))?;
    let mut fish = Vec::with_capacity(list.len());
    for (i, item) in list.iter().enumerate() {
        let path = format!("frame.fish[{i}]");
        let f = dict(&item, &path, &["id", "x", "y", "heading", "speed"])?;
        let id = required(f, &path, "id")?;
        let id = id
            .extract::<i64>()
            .ok()
            .filter(|a| (1..=254).contains(a))
            .ok_or_else(|| {
                bad(
                    &format!("{path}.id"),
                    format!("a fish's link address must be an integer in 1..=254, got {id}"),
                )
            })? as u8;
        if fish.iter().any(|o: &Observation| o.fish == id) {
            return Err(bad(
                &format!("{path}.id"),
                format!("fish {id} appears twice"),
            ));
        }
        let speed = match f.get_item("speed")? {
            Some(v) => number(&v, &format!("{path}.speed"))?,
            None => 0.0,
        };
        fish.push(Observation {
            fish: id,
            pose: pose(f, &path)?,
            speed,
        });
    }
    let obstacle = match d.get_item("obstacle")? {
        Some(o) if !o.is_none() => Some(pose(
            dict(&o, "frame.obstacle", &["x", "y", "heading"])?,
            "frame.obstacle",
        )?),
        _ => None,
    };
    Ok(Frame {
        t_us,
        fish,
        obstacle,
    })
}

/// A command as a dict: `{"fish", "type": "gait", "nu", "x"}` or
/// `{"fish", "type": "stop"}`.
fn command<'py>(py: Python<'py>, a: &Addressed) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("fish", a.fish)?;
    match a.command {
        Command::Gait { nu, x } => {
            d.set_item("type", "gait")?;
            d.set_item("nu", nu)?;
            d.set_item("x", x)?;
        }
        Command::Stop => d.set_item("type", "stop")?,
    }
    Ok(d)
}

/// One experiment read from a scenario file (`shoal_control::Scenario`):
/// the fish, the arena, the loop and one controller.
#[pyclass(module = "shoal._shoal", name = "ControlScenario", frozen)]
pub struct ControlScenario {
    core: Scenario,
}

#[pymethods]
impl ControlScenario {
    /// Reads, parses and validates a scenario file.
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Self> {
        Ok(Self {
            core: Scenario::load(&path).map_err(scenario_err)?,
        })
    }

    /// Parses and validates scenario TOML text; `file` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>"))]
    fn from_toml(text: &str, file: &str) -> PyResult<Self> {
        Ok(Self {
            core: Scenario::from_toml_str(text, file).map_err(scenario_err)?,
        })
    }

    /// The fish's link addresses in file order (a list of ints: a
    /// `Vec<u8>` would become `bytes`).
    #[getter]
    fn addresses(&self) -> Vec<u16> {
        self.core.addresses().into_iter().map(u16::from).collect()
    }

    /// The loop's rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.core.timing.rate_hz
    }

    /// The controller's name: goto, sequence, circle, formation or obstacle.
    #[getter]
    fn controller_name(&self) -> &'static str {
        self.core.controller.name()
    }

    /// The scenario as TOML text (parses back to the same scenario).
    fn to_toml(&self) -> PyResult<String> {
        self.core.to_toml().map_err(scenario_err)
    }

    /// A fresh controller of this scenario, ready to step.
    fn controller(&self) -> PyResult<ControlController> {
        let core = self.core.build().map_err(scenario_err)?;
        let link = Telemetry {
            fish: self
                .core
                .addresses()
                .into_iter()
                .map(|fish| FishLink {
                    fish,
                    link_up: true,
                    last_command_accepted: None,
                    safe: false,
                })
                .collect(),
        };
        Ok(ControlController {
            core,
            link,
            out: Vec::new(),
            done: false,
        })
    }

    fn __repr__(&self) -> String {
        format!(
            "Scenario(controller={:?}, fish={:?}, rate_hz={})",
            self.core.controller.name(),
            self.core.addresses(),
            self.core.timing.rate_hz
        )
    }
}

/// A host controller built from a scenario (`shoal_control::Controller`),
/// stepped frame by frame. The link telemetry it sees is every scenario
/// fish up.
#[pyclass(module = "shoal._shoal", name = "ControlController")]
pub struct ControlController {
    core: BuiltController,
    link: Telemetry,
    out: Vec<Addressed>,
    done: bool,
}

#[pymethods]
impl ControlController {
    /// The controller's name.
    #[getter]
    fn name(&self) -> &'static str {
        self.core.name()
    }

    /// One cycle on a camera frame dict; returns the commands as dicts.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        frame: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyList>> {
        let f = self::frame(frame)?;
        self.out.clear();
        self.done = self.core.step(&f, &self.link, &mut self.out) == Progress::Done;
        let cmds = self
            .out
            .iter()
            .map(|a| command(py, a))
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, cmds)
    }

    /// Whether the last step reported the experiment over.
    #[getter]
    fn done(&self) -> bool {
        self.done
    }

    /// The events since the last call, as dicts (`t_us`, `kind`, `fish`,
    /// `text`).
    fn take_events<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let evs = self
            .core
            .take_events()
            .into_iter()
            .map(|e| {
                let d = PyDict::new(py);
                d.set_item("t_us", e.t_us)?;
                d.set_item("kind", e.kind)?;
                d.set_item("fish", e.fish)?;
                d.set_item("text", e.text)?;
                Ok(d)
            })
            .collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, evs)
    }

    /// The controller's results so far (its JSON summary as Python
    /// objects).
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pythonize::pythonize(py, &self.core.summary()).map_err(|e| errors::parameter(e.to_string()))
    }

    /// Obstacle controller only: the next task may start (the fish and the
    /// obstacle are back). True if accepted; False otherwise and for every
    /// other controller.
    fn next_task(&mut self) -> bool {
        self.core.obstacle_mut().is_some_and(|o| o.next_task())
    }

    fn __repr__(&self) -> String {
        format!("Controller({:?}, done={})", self.core.name(), self.done)
    }
}

/// A setting of the loop (rate, duration) is a `ParameterError`; a device,
/// port or file that cannot be opened, or a failure while running, a
/// `LinkError` (an `OSError`).
fn io_err(e: ControlIoError) -> PyErr {
    match e {
        ControlIoError::Config { .. } => errors::parameter(e.to_string()),
        _ => errors::error(Kind::Link, e.to_string()),
    }
}

/// The pose source of `spec`: `udp://HOST:PORT` or `mcap:FILE`.
fn pose_source(spec: &str, fish: &[u8]) -> PyResult<Box<dyn PoseSource>> {
    if spec.starts_with("udp://") {
        let cfg = PoseFeedConfig {
            fish: Some(fish.to_vec()),
            ..PoseFeedConfig::default()
        };
        return Ok(Box::new(UdpPoses::bind(spec, cfg).map_err(io_err)?));
    }
    if let Some(path) = spec.strip_prefix("mcap:") {
        let src = McapReplay::open(path, ReplaySpeed::Recorded { factor: 1.0 }).map_err(io_err)?;
        return Ok(Box::new(src));
    }
    Err(errors::parameter(format!(
        "poses {spec:?}: use udp://HOST:PORT or mcap:FILE"
    )))
}

/// The radio of `spec`: `None` a dry radio (sends nothing), a device path
/// shared by every fish, or `ADDR=DEVICE,...` one device per fish.
fn radio(spec: Option<&str>, fish: &[u8], cfg: RadioConfig) -> PyResult<Box<dyn Radio>> {
    let Some(spec) = spec else {
        return Ok(Box::new(DryRadio::new(fish)));
    };
    if !spec.contains('=') {
        return Ok(Box::new(
            LinkRadio::open_shared(spec, fish, cfg).map_err(io_err)?,
        ));
    }
    let ports = spec
        .split(',')
        .map(|item| {
            let (a, d) = item
                .split_once('=')
                .ok_or_else(|| errors::parameter(format!("radio {item:?}: use ADDR=DEVICE")))?;
            let addr: u8 = a
                .trim()
                .parse()
                .map_err(|_| errors::parameter(format!("radio {item:?}: bad address {a:?}")))?;
            Ok((addr, d.trim().to_string()))
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(Box::new(
        LinkRadio::open_per_fish(&ports, cfg).map_err(io_err)?,
    ))
}

/// The loop's settings from a rate and an optional duration (s).
fn loop_config(rate_hz: f64, duration: Option<f64>) -> PyResult<LoopConfig> {
    let mut config = LoopConfig::at_rate(rate_hz).map_err(io_err)?;
    if let Some(d) = duration {
        if !(d.is_finite() && d > 0.0 && d <= 86_400.0) {
            return Err(errors::parameter(format!(
                "duration {d}: must be in (0, 86400] s"
            )));
        }
        config.max_duration = Some(Duration::from_secs_f64(d));
    }
    Ok(config)
}

/// What a run of the loop ended with: the loop's own result and, if
/// Python's signal check raised (Ctrl-C) while it ran, that exception.
struct LoopOutcome {
    report: Result<LoopReport, ControlIoError>,
    interrupted: Option<PyErr>,
}

/// Opens the pose source, the radio and the log (everything that can fail
/// before anything moves), then runs `controller` in the real-time loop on
/// a thread of its own with the GIL released. The calling thread checks
/// Python's signals every 50 ms; the first exception (Ctrl-C) sets `stop`,
/// which ends the loop the orderly way (every fish gets STOP, the log is
/// closed).
#[allow(clippy::too_many_arguments)]
fn run_loop<C: Controller>(
    py: Python<'_>,
    controller: &mut C,
    fish: &[u8],
    timing: &LoopSpec,
    poses: &str,
    radio: Option<&str>,
    log: Option<PathBuf>,
    duration: Option<f64>,
    stop: &AtomicBool,
) -> PyResult<LoopOutcome> {
    let config = loop_config(timing.rate_hz, duration)?;
    let mut rcfg = RadioConfig::new(timing.baud);
    rcfg.utilization = timing.utilization;
    let mut src = pose_source(poses, fish)?;
    let mut radio = self::radio(radio, fish, rcfg)?;
    let mut log = match &log {
        Some(p) => Some(ControlLog::create(p).map_err(io_err)?),
        None => None,
    };
    let mut interrupted: Option<PyErr> = None;
    let report = std::thread::scope(|s| {
        let handle = s.spawn(|| {
            // Attached once and detached at once: the thread keeps one
            // Python thread state for the whole run, so a controller that
            // calls into Python takes the GIL without creating and
            // destroying a thread state every cycle.
            Python::attach(|py| {
                py.detach(|| {
                    shoal_control::rt::run(
                        controller,
                        src.as_mut(),
                        radio.as_mut(),
                        &config,
                        log.as_mut(),
                        stop,
                    )
                })
            })
        });
        while !handle.is_finished() {
            py.detach(|| std::thread::sleep(Duration::from_millis(50)));
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                interrupted = Some(e);
                stop.store(true, Ordering::SeqCst);
            }
        }
        py.detach(|| handle.join())
    })
    .map_err(|_| errors::error(Kind::Link, "the control loop panicked"))?;
    Ok(LoopOutcome {
        report,
        interrupted,
    })
}

/// Runs a scenario's controller in the real-time loop (`shoal control`)
/// with the GIL released; returns `shoal control --json`'s summary as JSON
/// text. Python's signals (Ctrl-C) are checked every 50 ms and stop the
/// loop (every fish gets STOP) before the exception is raised.
#[pyfunction]
#[pyo3(signature = (scenario, poses, radio = None, log = None, duration = None))]
fn control_run(
    py: Python<'_>,
    scenario: &ControlScenario,
    poses: &str,
    radio: Option<&str>,
    log: Option<PathBuf>,
    duration: Option<f64>,
) -> PyResult<String> {
    let sc = &scenario.core;
    let fish = sc.addresses();
    let mut controller = sc.build().map_err(scenario_err)?;
    let stop = AtomicBool::new(false);
    let out = run_loop(
        py,
        &mut controller,
        &fish,
        &sc.timing,
        poses,
        radio,
        log,
        duration,
        &stop,
    )?;
    if let Some(e) = out.interrupted {
        return Err(e);
    }
    let report = out.report.map_err(io_err)?;
    let summary = serde_json::json!({
        "schema_version": 1,
        "loop": report,
        "controller": controller.summary(),
    });
    Ok(summary.to_string())
}

// ---- a host controller written in Python --------------------------------

/// The fish and the loop of an experiment whose controller is written in
/// Python: what the real-time loop itself reads (the pose feed's and the
/// radio's fish, the cycle rate, the radio's budget). A controller's own
/// parameters (arena, targets, gains) are the Python object's business.
#[pyclass(module = "shoal._shoal", name = "ControlSetup", frozen)]
pub struct ControlSetup {
    fish: Vec<u8>,
    timing: LoopSpec,
}

#[pymethods]
impl ControlSetup {
    /// Checks and keeps the fish's link addresses (1..=254, distinct, 1 to
    /// 254 of them) and the loop: `rate_hz` in [0.1, 1000], `baud` in
    /// 1200..=10000000, `utilization` in (0, 1], and the radio must carry
    /// at least one command per second to every fish.
    #[new]
    #[pyo3(signature = (fish, rate_hz = 25.0, baud = 115_200, utilization = 0.8))]
    fn new(fish: Vec<i64>, rate_hz: f64, baud: i64, utilization: f64) -> PyResult<Self> {
        if fish.is_empty() || fish.len() > 254 {
            return Err(errors::parameter(format!(
                "invalid `fish`: needs 1..=254 link addresses, got {}",
                fish.len()
            )));
        }
        let mut addrs: Vec<u8> = Vec::with_capacity(fish.len());
        for (i, &a) in fish.iter().enumerate() {
            let a = u8::try_from(a)
                .ok()
                .filter(|a| (1..=254).contains(a))
                .ok_or_else(|| {
                    errors::parameter(format!(
                        "invalid `fish[{i}]`: a link address is an integer in 1..=254, got {a}"
                    ))
                })?;
            if addrs.contains(&a) {
                return Err(errors::parameter(format!(
                    "invalid `fish[{i}]`: fish {a} appears twice"
                )));
            }
            addrs.push(a);
        }
        let baud = u32::try_from(baud)
            .ok()
            .filter(|b| (1200..=10_000_000).contains(b))
            .ok_or_else(|| {
                errors::parameter(format!(
                    "invalid `baud`: must be in 1200..=10000000, got {baud}"
                ))
            })?;
        let timing = LoopSpec {
            rate_hz,
            baud,
            utilization,
        };
        timing.validate(addrs.len()).map_err(|e| match e {
            ControlError::Invalid { field, reason } => errors::parameter(format!(
                "invalid `{}`: {reason}",
                field.trim_start_matches("loop.")
            )),
            other => errors::parameter(other.to_string()),
        })?;
        // The loop's own range of rates, checked here rather than at run.
        LoopConfig::at_rate(rate_hz).map_err(|e| {
            errors::parameter(format!(
                "invalid `rate_hz`: {}",
                e.to_string().trim_start_matches("invalid rate: ")
            ))
        })?;
        Ok(Self {
            fish: addrs,
            timing,
        })
    }

    /// The fish's link addresses, in the order given (a list of ints).
    #[getter]
    fn addresses(&self) -> Vec<u16> {
        self.fish.iter().map(|&a| u16::from(a)).collect()
    }

    /// The loop's rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.timing.rate_hz
    }

    /// The command radio's baud rate (8N1).
    #[getter]
    fn baud(&self) -> u32 {
        self.timing.baud
    }

    /// The share of the radio channel the command budget plans with.
    #[getter]
    fn utilization(&self) -> f64 {
        self.timing.utilization
    }

    fn __repr__(&self) -> String {
        format!(
            "Setup(fish={:?}, rate_hz={}, baud={}, utilization={})",
            self.fish, self.timing.rate_hz, self.timing.baud, self.timing.utilization
        )
    }
}

/// Samples kept per cost statistic (ten minutes at 25 Hz, as the loop's).
const COST_CAPACITY: usize = shoal_control::stats::DEFAULT_CAPACITY;

/// A window of nanosecond samples (the loop's statistics are whole µs,
/// too coarse for the parts of a step): all-time count, mean and maximum,
/// nearest-rank percentiles over the last [`COST_CAPACITY`] samples.
#[derive(Debug, Default)]
struct NsSamples {
    ring: Vec<u32>,
    next: usize,
    count: u64,
    sum: u128,
    max: u64,
}

impl NsSamples {
    fn record(&mut self, d: Duration) {
        let ns = u64::try_from(d.as_nanos()).unwrap_or(u64::MAX);
        let v = u32::try_from(ns).unwrap_or(u32::MAX);
        if self.ring.len() < COST_CAPACITY {
            self.ring.push(v);
        } else if let Some(slot) = self.ring.get_mut(self.next) {
            *slot = v;
        }
        self.next = (self.next + 1) % COST_CAPACITY;
        self.count += 1;
        self.sum += u128::from(ns);
        self.max = self.max.max(ns);
    }

    /// `{count, p50_us, p99_us, max_us, mean_us}`, µs with ns resolution.
    fn summary(&self) -> serde_json::Value {
        let mut v = self.ring.clone();
        v.sort_unstable();
        let pct = |p: f64| {
            let rank = (p / 100.0 * v.len() as f64).ceil() as usize;
            let k = rank.clamp(1, v.len().max(1)) - 1;
            v.get(k).map_or(0.0, |&ns| f64::from(ns) / 1e3)
        };
        let mean = if self.count == 0 {
            0.0
        } else {
            self.sum as f64 / self.count as f64 / 1e3
        };
        serde_json::json!({
            "count": self.count,
            "p50_us": pct(50.0),
            "p99_us": pct(99.0),
            "max_us": self.max as f64 / 1e3,
            "mean_us": mean,
        })
    }
}

/// Where a step's time went: waiting for the GIL, building the frame and
/// link dicts, the Python call(s) (`step`, and `events` if given), and
/// checking and converting what came back; `total` is the whole step as
/// the loop sees it.
#[derive(Debug, Default)]
struct PyCost {
    gil_wait: NsSamples,
    to_python: NsSamples,
    python: NsSamples,
    from_python: NsSamples,
    total: NsSamples,
}

impl PyCost {
    fn summary(&self) -> serde_json::Value {
        serde_json::json!({
            "gil_wait": self.gil_wait.summary(),
            "to_python": self.to_python.summary(),
            "python": self.python.summary(),
            "from_python": self.from_python.summary(),
            "total": self.total.summary(),
        })
    }
}

/// Why a Python controller ended the run.
enum PyFailure {
    /// `step`, `events` or `summary` raised this exception.
    Raised { err: PyErr, during: String },
    /// What it returned is not valid (the message names the field).
    Invalid { message: String, during: String },
}

/// A failure found while checking a return value: a message (a
/// `ParameterError`), or an exception a Python object raised while being
/// read (`__float__`, `__eq__` ...).
enum Bad {
    Message(String),
    Raised(PyErr),
}

impl From<PyErr> for Bad {
    fn from(e: PyErr) -> Self {
        Bad::Raised(e)
    }
}

fn bad_ret(path: &str, reason: impl std::fmt::Display) -> Bad {
    Bad::Message(format!("invalid `{path}`: {reason}"))
}

/// The value `key` of the gait command at `path`: a finite number in
/// [lo, hi].
fn gait_value(
    v: Option<Bound<'_, PyAny>>,
    path: &str,
    key: &str,
    lo: f64,
    hi: f64,
    unit: &str,
) -> Result<f64, Bad> {
    let p = format!("{path}.{key}");
    let v = v.ok_or_else(|| bad_ret(&p, "is missing (a gait command needs `nu` and `x`)"))?;
    let f: f64 = v
        .extract()
        .ok()
        .filter(|_| !v.is_instance_of::<PyBool>())
        .ok_or_else(|| bad_ret(&p, format!("must be a number, got {}", type_name(&v))))?;
    if f.is_finite() && (lo..=hi).contains(&f) {
        Ok(f)
    } else {
        Err(bad_ret(
            &p,
            format!("must be in [{lo}, {hi}] {unit}, got {f}"),
        ))
    }
}

/// `repr(v)`, or `?` if that raises.
fn repr(v: &Bound<'_, PyAny>) -> String {
    v.repr().map_or_else(|_| "?".into(), |r| r.to_string())
}

/// The error for a dict at `path` with a key outside `allowed`.
fn unknown_key(d: &Bound<'_, PyDict>, path: &str, allowed: &[&str], hint: &str) -> Bad {
    let k = d
        .keys()
        .iter()
        .find(|k| {
            !k.extract::<String>()
                .is_ok_and(|k| allowed.contains(&k.as_str()))
        })
        .map_or_else(|| "?".into(), |k| repr(&k));
    bad_ret(path, format!("unknown key {k} ({hint})"))
}

/// A controller written in Python, driven by the real-time loop: each
/// cycle with a new frame it takes the GIL, gives `step` the frame and the
/// link telemetry as dicts, and checks what comes back before anything is
/// sent. A failure (an exception, a bad return value) is kept, nothing of
/// that step is sent, and the stop flag is set: the loop then ends as on
/// Ctrl-C (every fish gets STOP, the log is closed) and the failure is
/// raised in the caller.
struct PyHostController {
    step_fn: Py<PyAny>,
    events_fn: Option<Py<PyAny>>,
    summary_fn: Option<Py<PyAny>>,
    fish: Vec<u8>,
    stop: Arc<AtomicBool>,
    steps: u64,
    events: Vec<Event>,
    failure: Option<PyFailure>,
    /// A failure of `summary`, which the trait calls through `&self`.
    summary_failure: Mutex<Option<PyFailure>>,
    cost: PyCost,
}

impl PyHostController {
    /// The frame as the dict of `Controller.step`'s input.
    fn frame_dict<'py>(py: Python<'py>, f: &Frame) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item(intern!(py, "t_us"), f.t_us)?;
        let fish = PyList::empty(py);
        for o in &f.fish {
            let e = PyDict::new(py);
            e.set_item(intern!(py, "id"), o.fish)?;
            e.set_item(intern!(py, "x"), o.pose.x)?;
            e.set_item(intern!(py, "y"), o.pose.y)?;
            e.set_item(intern!(py, "heading"), o.pose.heading)?;
            e.set_item(intern!(py, "speed"), o.speed)?;
            fish.append(e)?;
        }
        d.set_item(intern!(py, "fish"), fish)?;
        match f.obstacle {
            Some(p) => {
                let o = PyDict::new(py);
                o.set_item(intern!(py, "x"), p.x)?;
                o.set_item(intern!(py, "y"), p.y)?;
                o.set_item(intern!(py, "heading"), p.heading)?;
                d.set_item(intern!(py, "obstacle"), o)?;
            }
            None => d.set_item(intern!(py, "obstacle"), py.None())?,
        }
        Ok(d)
    }

    /// The telemetry as a list of dicts, one per fish of the setup.
    fn link_list<'py>(py: Python<'py>, t: &Telemetry) -> PyResult<Bound<'py, PyList>> {
        let l = PyList::empty(py);
        for f in &t.fish {
            let d = PyDict::new(py);
            d.set_item(intern!(py, "fish"), f.fish)?;
            d.set_item(intern!(py, "link_up"), f.link_up)?;
            d.set_item(
                intern!(py, "last_command_accepted"),
                f.last_command_accepted,
            )?;
            d.set_item(intern!(py, "safe"), f.safe)?;
            l.append(d)?;
        }
        Ok(l)
    }

    /// A fish address of the setup at `path`.
    fn address(&self, v: &Bound<'_, PyAny>, path: &str) -> Result<u8, Bad> {
        let a = v
            .extract::<i64>()
            .ok()
            .filter(|_| !v.is_instance_of::<PyBool>())
            .ok_or_else(|| bad_ret(path, format!("must be an integer, got {}", type_name(v))))?;
        u8::try_from(a)
            .ok()
            .filter(|a| self.fish.contains(a))
            .ok_or_else(|| {
                bad_ret(
                    path,
                    format!("fish {a} is not one of the setup's fish {:?}", self.fish),
                )
            })
    }

    /// Checks `step`'s return value and converts it into `out`; returns the
    /// done flag.
    fn commands(&self, ret: &Bound<'_, PyAny>, out: &mut Vec<Addressed>) -> Result<bool, Bad> {
        let py = ret.py();
        let (list, done) = match ret.cast::<PyTuple>() {
            Ok(t) if t.len() == 2 => {
                let flag = t.get_item(1)?;
                let done = flag
                    .cast::<PyBool>()
                    .map_err(|_| {
                        bad_ret(
                            "step()[1]",
                            format!("the done flag must be a bool, got {}", type_name(&flag)),
                        )
                    })?
                    .is_true();
                (t.get_item(0)?, done)
            }
            _ => (ret.clone(), false),
        };
        let list = list.cast::<PyList>().map_err(|_| {
            Bad::Message(format!(
                "invalid `step()`: must return a list of command dicts or a (list, bool) tuple, got {}",
                type_name(ret)
            ))
        })?;
        for (i, item) in list.iter().enumerate() {
            let path = format!("commands[{i}]");
            let d = item.cast::<PyDict>().map_err(|_| {
                bad_ret(
                    &path,
                    format!("must be a command dict, got {}", type_name(&item)),
                )
            })?;
            let fish = d.get_item(intern!(py, "fish"))?;
            let kind = d.get_item(intern!(py, "type"))?;
            let nu = d.get_item(intern!(py, "nu"))?;
            let x = d.get_item(intern!(py, "x"))?;
            let known = [&fish, &kind, &nu, &x]
                .iter()
                .filter(|v| v.is_some())
                .count();
            if d.len() > known {
                return Err(unknown_key(
                    d,
                    &path,
                    &["fish", "type", "nu", "x"],
                    "a command has `fish`, `type` and, for a gait, `nu` and `x`",
                ));
            }
            let fish = fish.ok_or_else(|| bad_ret(&format!("{path}.fish"), "is missing"))?;
            let fish = self.address(&fish, &format!("{path}.fish"))?;
            if out.iter().any(|a| a.fish == fish) {
                return Err(bad_ret(
                    &format!("{path}.fish"),
                    format!("fish {fish} has a second command in this step (at most one per fish)"),
                ));
            }
            let kind = kind.ok_or_else(|| bad_ret(&format!("{path}.type"), "is missing"))?;
            let command = if kind.eq(intern!(py, "gait"))? {
                Command::Gait {
                    nu: gait_value(nu, &path, "nu", MIN_NU, MAX_NU, "Hz")?,
                    x: gait_value(x, &path, "x", -MAX_X, MAX_X, "rad")?,
                }
            } else if kind.eq(intern!(py, "stop"))? {
                if let Some(key) = [("nu", &nu), ("x", &x)]
                    .iter()
                    .find_map(|(k, v)| v.as_ref().map(|_| *k))
                {
                    return Err(bad_ret(
                        &format!("{path}.{key}"),
                        "a stop command takes no `nu` or `x`",
                    ));
                }
                Command::Stop
            } else {
                return Err(bad_ret(
                    &format!("{path}.type"),
                    format!("must be \"gait\" or \"stop\", got {}", repr(&kind)),
                ));
            };
            out.push(Addressed { fish, command });
        }
        Ok(done)
    }

    /// Checks `events()`'s return value and keeps the events (`t_us`
    /// defaults to the frame's).
    fn take_py_events(&mut self, ret: &Bound<'_, PyAny>, t_us: u64) -> Result<(), Bad> {
        let py = ret.py();
        let list = ret.cast::<PyList>().map_err(|_| {
            Bad::Message(format!(
                "invalid `events()`: must return a list of event dicts, got {}",
                type_name(ret)
            ))
        })?;
        for (i, item) in list.iter().enumerate() {
            let path = format!("events()[{i}]");
            let d = item.cast::<PyDict>().map_err(|_| {
                bad_ret(
                    &path,
                    format!("must be an event dict, got {}", type_name(&item)),
                )
            })?;
            let mut ev = Event {
                t_us,
                kind: String::new(),
                fish: None,
                text: String::new(),
            };
            let key = |k: &str| format!("{path}.{k}");
            let kind = d.get_item(intern!(py, "kind"))?;
            let text = d.get_item(intern!(py, "text"))?;
            let fish = d.get_item(intern!(py, "fish"))?;
            let t = d.get_item(intern!(py, "t_us"))?;
            let known = [&kind, &text, &fish, &t]
                .iter()
                .filter(|v| v.is_some())
                .count();
            if d.len() > known {
                return Err(unknown_key(
                    d,
                    &path,
                    &["kind", "text", "fish", "t_us"],
                    "an event has `kind` and optionally `text`, `fish`, `t_us`",
                ));
            }
            let kind = kind.ok_or_else(|| bad_ret(&key("kind"), "is missing"))?;
            ev.kind = kind
                .extract::<String>()
                .ok()
                .filter(|s| !s.is_empty())
                .ok_or_else(|| {
                    bad_ret(
                        &key("kind"),
                        format!("must be a non-empty str, got {}", repr(&kind)),
                    )
                })?;
            if let Some(v) = text {
                ev.text = v.extract::<String>().map_err(|_| {
                    bad_ret(
                        &key("text"),
                        format!("must be a str, got {}", type_name(&v)),
                    )
                })?;
            }
            if let Some(v) = fish
                && !v.is_none()
            {
                ev.fish = Some(self.address(&v, &key("fish"))?);
            }
            if let Some(v) = t {
                ev.t_us = v.extract::<u64>().map_err(|_| {
                    bad_ret(
                        &key("t_us"),
                        format!("must be an integer >= 0 (µs), got {}", repr(&v)),
                    )
                })?;
            }
            self.events.push(ev);
        }
        Ok(())
    }

    /// One step under the GIL; `t0` is when the GIL was asked for.
    fn step_gil(
        &mut self,
        py: Python<'_>,
        frame: &Frame,
        link: &Telemetry,
        out: &mut Vec<Addressed>,
        t0: Instant,
    ) -> Result<bool, PyFailure> {
        let t1 = Instant::now();
        let (k, t_us) = (self.steps, frame.t_us);
        // Formatted only on failure.
        let during = move || format!("step {k} (frame t_us {t_us})");
        let raised = |err: PyErr, what: &str| PyFailure::Raised {
            err,
            during: format!("{what} of {}", during()),
        };
        let args = Self::frame_dict(py, frame)
            .and_then(|f| Ok((f, Self::link_list(py, link)?)))
            .map_err(|e| raised(e, "building the frame"))?;
        let t2 = Instant::now();
        let ret = self
            .step_fn
            .bind(py)
            .call1(args)
            .map_err(|e| raised(e, "step()"))?;
        let evs = match &self.events_fn {
            Some(f) => Some(f.bind(py).call0().map_err(|e| raised(e, "events()"))?),
            None => None,
        };
        let t3 = Instant::now();
        let checked = self.commands(&ret, out).and_then(|done| {
            if let Some(evs) = &evs {
                self.take_py_events(evs, frame.t_us)?;
            }
            Ok(done)
        });
        let done = checked.map_err(|b| match b {
            Bad::Message(message) => PyFailure::Invalid {
                message,
                during: during(),
            },
            Bad::Raised(err) => raised(err, "reading the return value"),
        })?;
        let t4 = Instant::now();
        self.cost.gil_wait.record(t1 - t0);
        self.cost.to_python.record(t2 - t1);
        self.cost.python.record(t3 - t2);
        self.cost.from_python.record(t4 - t3);
        self.cost.total.record(t4 - t0);
        Ok(done)
    }

    /// Keeps the first failure, logs it as an event and asks the loop to
    /// stop.
    fn fail(&mut self, f: PyFailure, t_us: u64) {
        let text = match &f {
            PyFailure::Raised { err, during } => format!("{during} raised {err}"),
            PyFailure::Invalid { message, during } => format!("{during}: {message}"),
        };
        self.events.push(Event {
            t_us,
            kind: "python_error".into(),
            fish: None,
            text,
        });
        if self.failure.is_none() {
            self.failure = Some(f);
        }
        self.stop.store(true, Ordering::SeqCst);
    }

    /// The Python summary as JSON (`json.dumps` with `allow_nan=False`).
    fn py_summary(&self) -> Result<serde_json::Value, PyFailure> {
        let Some(f) = &self.summary_fn else {
            return Ok(serde_json::Value::Null);
        };
        Python::attach(|py| {
            let raised = |err: PyErr| PyFailure::Raised {
                err,
                during: "summary()".into(),
            };
            let v = f.bind(py).call0().map_err(raised)?;
            let kw = PyDict::new(py);
            kw.set_item("allow_nan", false).map_err(raised)?;
            let text: String = py
                .import("json")
                .and_then(|j| j.call_method("dumps", (&v,), Some(&kw)))
                .and_then(|t| t.extract())
                .map_err(|e| PyFailure::Invalid {
                    message: format!(
                        "invalid `summary()`: must return a JSON-serialisable object without NaN or infinity ({e})"
                    ),
                    during: "the end of the run".into(),
                })?;
            serde_json::from_str(&text).map_err(|e| PyFailure::Invalid {
                message: format!("invalid `summary()`: {e}"),
                during: "the end of the run".into(),
            })
        })
    }
}

impl Controller for PyHostController {
    fn name(&self) -> &'static str {
        "python"
    }

    fn step(&mut self, frame: &Frame, link: &Telemetry, out: &mut Vec<Addressed>) -> Progress {
        if self.failure.is_some() {
            // The stop flag is set; the loop ends before the next cycle.
            return Progress::Running;
        }
        let t0 = Instant::now();
        let r = Python::attach(|py| self.step_gil(py, frame, link, out, t0));
        self.steps += 1;
        match r {
            Ok(true) => Progress::Done,
            Ok(false) => Progress::Running,
            Err(f) => {
                // Nothing of a failed step is sent.
                out.clear();
                self.fail(f, frame.t_us);
                Progress::Running
            }
        }
    }

    fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    fn summary(&self) -> serde_json::Value {
        match self.py_summary() {
            Ok(v) => v,
            Err(f) => {
                let text = match &f {
                    PyFailure::Raised { err, .. } => format!("summary() raised {err}"),
                    PyFailure::Invalid { message, .. } => message.clone(),
                };
                if let Ok(mut slot) = self.summary_failure.lock()
                    && slot.is_none()
                {
                    *slot = Some(f);
                }
                serde_json::json!({ "error": text })
            }
        }
    }
}

/// "STOP acknowledged by [..], not by [..]", or why the STOP failed.
fn stop_outcome(report: &Result<LoopReport, ControlIoError>) -> String {
    match report {
        Ok(r) => match (&r.stop, &r.stop_error) {
            (Some(s), _) => format!(
                "every fish was sent STOP (acknowledged by {:?}, not by {:?})",
                s.acknowledged, s.unacknowledged
            ),
            (None, Some(e)) => format!("the final STOP failed: {e}"),
            (None, None) => "no final STOP report".into(),
        },
        Err(e) => format!("the loop failed: {e}"),
    }
}

/// The exception to raise for a Python controller's failure: its own
/// exception (traceback kept) with a note saying where it was raised and
/// what was done, or a `ParameterError` naming the bad field.
fn failure_err(py: Python<'_>, f: PyFailure, stopped: &str) -> PyErr {
    match f {
        PyFailure::Raised { err, during } => {
            let note = format!(
                "raised by the Python controller's {during} in shoal.control.run; the run was stopped and {stopped}"
            );
            let v = err.value(py);
            if v.hasattr("add_note").unwrap_or(false) {
                let _ = v.call_method1("add_note", (note,));
            }
            err
        }
        PyFailure::Invalid { message, during } => errors::parameter(format!(
            "Python controller, {during}: {message}; the run was stopped and {stopped}"
        )),
    }
}

/// Runs a controller written in Python in the real-time loop: `step(frame,
/// link)` (and `events()` after it, if given) each cycle with a new frame,
/// `summary()` at the end. Returns the report as JSON text (`schema_version`,
/// `loop`, `controller`: the Python summary, `python_cost`). A failure of
/// the controller stops the run (every fish gets STOP, the log is closed)
/// and is raised: its own exception, or `ParameterError` for a bad return
/// value. Ctrl-C as for `control_run`.
#[pyfunction]
#[pyo3(signature = (setup, step, events, summary, poses, radio = None, log = None, duration = None))]
#[allow(clippy::too_many_arguments)]
fn control_run_python(
    py: Python<'_>,
    setup: &ControlSetup,
    step: Py<PyAny>,
    events: Option<Py<PyAny>>,
    summary: Option<Py<PyAny>>,
    poses: &str,
    radio: Option<&str>,
    log: Option<PathBuf>,
    duration: Option<f64>,
) -> PyResult<String> {
    for (name, f) in [
        ("step", Some(&step)),
        ("events", events.as_ref()),
        ("summary", summary.as_ref()),
    ] {
        if let Some(f) = f
            && !f.bind(py).is_callable()
        {
            return Err(errors::parameter(format!(
                "the controller's `{name}` must be callable"
            )));
        }
    }
    let stop = Arc::new(AtomicBool::new(false));
    let mut controller = PyHostController {
        step_fn: step,
        events_fn: events,
        summary_fn: summary,
        fish: setup.fish.clone(),
        stop: Arc::clone(&stop),
        steps: 0,
        events: Vec::new(),
        failure: None,
        summary_failure: Mutex::new(None),
        cost: PyCost::default(),
    };
    let out = run_loop(
        py,
        &mut controller,
        &setup.fish,
        &setup.timing,
        poses,
        radio,
        log,
        duration,
        &stop,
    )?;
    let summary_failure = controller
        .summary_failure
        .lock()
        .ok()
        .and_then(|mut s| s.take());
    if let Some(f) = controller.failure.take().or(summary_failure) {
        return Err(failure_err(py, f, &stop_outcome(&out.report)));
    }
    if let Some(e) = out.interrupted {
        return Err(e);
    }
    let report = out.report.map_err(io_err)?;
    let summary = serde_json::json!({
        "schema_version": 1,
        "controller": report.controller,
        "python_cost": controller.cost.summary(),
        "loop": report,
    });
    Ok(summary.to_string())
}

/// Registers the classes and the functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<ControlScenario>()?;
    m.add_class::<ControlController>()?;
    m.add_class::<ControlSetup>()?;
    m.add_function(wrap_pyfunction!(control_run, m)?)?;
    m.add_function(wrap_pyfunction!(control_run_python, m)?)?;
    Ok(())
}
