//! Bindings of `shoal-sim2d`: run a scenario (TOML text) and get the
//! trajectories and events as numpy arrays; one-fish speed / radius
//! measurements for the calibration curves.

use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use std::sync::atomic::{AtomicBool, Ordering};

use crate::errors::{self, Kind};
use crate::interrupt;
use shoal_sim2d::run::{Flow, Monitor, RunOutput};
use shoal_sim2d::scenario::ObstacleScenario;
use shoal_sim2d::tune::{self, TuneSettings, TunedRow};
use shoal_sim2d::{FishParams, FormationScenario, Kind as SimKind, Scenario, SimError};

fn to_py(e: SimError) -> PyErr {
    match e {
        SimError::Scenario { .. } => errors::error(Kind::Parse, e.to_string()),
        _ => errors::parameter(e.to_string()),
    }
}

/// A run's monitor: stops it once `.0` is set (Ctrl-C).
struct Cancel<'a>(&'a AtomicBool);

impl Monitor for Cancel<'_> {
    fn tick(&mut self, _: &RunOutput, _: f64) -> Flow {
        if self.0.load(Ordering::Relaxed) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// Parses and validates a scenario given as TOML text, without running it.
#[pyfunction]
#[pyo3(signature = (toml, file = "<string>"))]
fn sim_check(toml: &str, file: &str) -> PyResult<()> {
    Scenario::from_toml_str(toml, file).map_err(to_py)?;
    Ok(())
}

/// Runs a scenario given as TOML text (its `seed` replaced by `seed` when
/// given) and returns a dict of numpy arrays (see `shoal.sim.run`).
#[pyfunction]
#[pyo3(signature = (toml, file = "<string>", mcap = None, png = None, seed = None))]
fn sim_run<'py>(
    py: Python<'py>,
    toml: &str,
    file: &str,
    mcap: Option<String>,
    png: Option<String>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut s = Scenario::from_toml_str(toml, file).map_err(to_py)?;
    if let Some(seed) = seed {
        s.seed = seed;
    }
    if mcap.is_some() {
        s.output.mcap = mcap;
    }
    if png.is_some() {
        s.output.png = png;
    }
    let out = interrupt::run(py, |cancel| -> Result<_, SimError> {
        let out = shoal_sim2d::run(&s, &mut Cancel(cancel))?;
        if cancel.load(Ordering::Relaxed) {
            // Interrupted: the caller raises, nothing is written.
            return Ok(out);
        }
        {
            if let Some(p) = &s.output.mcap {
                shoal_sim2d::log::write_mcap_file(&out, p)?;
            }
            if let Some(p) = &s.output.png {
                let b = shoal_sim2d::render::render_png(&out, 300.0)?;
                std::fs::write(p, b).map_err(|e| SimError::io(p, e))?;
            }
        }
        Ok(out)
    })?
    .map_err(to_py)?;
    let d = PyDict::new(py);
    let summary =
        pythonize::pythonize(py, &out.summary).map_err(|e| errors::parameter(e.to_string()))?;
    d.set_item("summary", summary)?;
    let nf = out.frames.len();
    let nfish = out.frames.first().map(|f| f.fish.len()).unwrap_or(0);
    let t: Vec<f64> = out.frames.iter().map(|f| f.t).collect();
    d.set_item("t", t.into_pyarray(py))?;
    let mut pose = Vec::with_capacity(nf * nfish * 3);
    let mut com = Vec::with_capacity(nf * nfish * 2);
    let mut joints = Vec::with_capacity(nf * nfish * 3);
    let mut targets = Vec::with_capacity(nf * nfish * 3);
    let mut phases = Vec::with_capacity(nf * nfish * 3);
    let mut command = Vec::with_capacity(nf * nfish * 2);
    for f in &out.frames {
        for x in &f.fish {
            pose.extend([x.pose.x, x.pose.y, x.pose.heading]);
            com.extend(x.com);
            joints.extend(x.joints);
            targets.extend(x.targets);
            phases.extend(x.phases);
            command.extend([x.command.0, x.command.1]);
        }
    }
    let arr3 = |v: Vec<f64>, k: usize| -> PyResult<Bound<'py, PyArray3<f64>>> {
        v.into_pyarray(py)
            .reshape([nf, nfish, k])
            .map_err(|e| errors::parameter(e.to_string()))
    };
    d.set_item("pose", arr3(pose, 3)?)?;
    d.set_item("com", arr3(com, 2)?)?;
    d.set_item("joints", arr3(joints, 3)?)?;
    d.set_item("targets", arr3(targets, 3)?)?;
    d.set_item("phases", arr3(phases, 3)?)?;
    d.set_item("command", arr3(command, 2)?)?;
    let obstacle: Vec<f64> = out
        .frames
        .iter()
        .filter_map(|f| f.obstacle.map(|p| [f.t, p.x, p.y, p.heading]))
        .flatten()
        .collect();
    let no = obstacle.len() / 4;
    let arr2 = |v: Vec<f64>, r: usize, k: usize| -> PyResult<Bound<'py, PyArray2<f64>>> {
        v.into_pyarray(py)
            .reshape([r, k])
            .map_err(|e| errors::parameter(e.to_string()))
    };
    d.set_item("obstacle", arr2(obstacle, no, 4)?)?;
    let cam: Vec<f64> = out
        .camera
        .iter()
        .flat_map(|o| [o.t, o.fish as f64, o.x, o.y, o.heading, o.speed])
        .collect();
    let nc = cam.len() / 6;
    d.set_item("camera", arr2(cam, nc, 6)?)?;
    let tasks: Vec<f64> = out
        .tasks
        .iter()
        .flat_map(|t| {
            [
                t.index as f64,
                t.initiator.map(|i| i as f64).unwrap_or(-1.0),
                t.n_c as f64,
                t.n_b as f64,
                if t.success { 1.0 } else { 0.0 },
                t.time,
            ]
        })
        .collect();
    let nt = tasks.len() / 6;
    d.set_item("tasks", arr2(tasks, nt, 6)?)?;
    let events: Vec<(f64, String, i64, String)> = out
        .events
        .iter()
        .map(|e| {
            (
                e.t,
                e.kind.clone(),
                e.fish.map(|f| f as i64).unwrap_or(-1),
                e.text.clone(),
            )
        })
        .collect();
    d.set_item("events", events)?;
    // Formation scenario (section 4.3): neighbour pairs, the max antiphase
    // error and the pairs' phase differences per frame (empty otherwise).
    let (pairs, errs, diffs) = match &out.formation {
        Some(r) => (
            r.pairs
                .iter()
                .flat_map(|p| [p[0] as i64, p[1] as i64])
                .collect::<Vec<i64>>(),
            r.errors.clone(),
            r.differences.clone(),
        ),
        None => (Vec::new(), Vec::new(), Vec::new()),
    };
    let np = pairs.len() / 2;
    d.set_item(
        "pairs",
        pairs
            .into_pyarray(py)
            .reshape([np, 2])
            .map_err(|e| errors::parameter(e.to_string()))?,
    )?;
    let ne = errs.len();
    d.set_item("antiphase_error", errs.into_pyarray(py))?;
    d.set_item("phase_differences", arr2(diffs, ne, np)?)?;
    // Mixed shoal (`kind = "shoal"`): the fish agents of every logged
    // frame, (frames, agents, 3) = x, y (m), heading (rad); empty otherwise.
    let (agents, na_frames, na) = match &out.agents {
        Some(r) => {
            let na = r.frames.first().map_or(0, Vec::len);
            let v: Vec<f64> = r
                .frames
                .iter()
                .flat_map(|f| f.iter().flat_map(|a| [a.x, a.y, a.heading]))
                .collect();
            (v, r.frames.len(), na)
        }
        None => (Vec::new(), 0, 0),
    };
    if agents.len() != na_frames * na * 3 {
        return Err(errors::parameter(
            "the agents' frames do not all hold the same number of agents",
        ));
    }
    d.set_item(
        "agents",
        agents
            .into_pyarray(py)
            .reshape([na_frames, na, 3])
            .map_err(|e| errors::parameter(e.to_string()))?,
    )?;
    Ok(d)
}

/// `sim_measure`'s run: duration and settling time, s (section 3.3.3).
const MEASURE_DURATION: f64 = 12.0;
const MEASURE_SETTLE: f64 = 6.0;

/// One fish in open water under a constant (freq, offset) command: returns
/// (speed m/s, radius m, yaw rate rad/s, joint amplitudes) after `settle` s.
/// Defaults: offset 0, 12 s, settle 6 s, dt that of a scenario (1 ms).
#[pyfunction]
#[pyo3(signature = (freq, offset = None, *, duration = None, settle = None, dt = None))]
fn sim_measure<'py>(
    py: Python<'py>,
    freq: f64,
    offset: Option<f64>,
    duration: Option<f64>,
    settle: Option<f64>,
    dt: Option<f64>,
) -> PyResult<(f64, f64, f64, Bound<'py, PyArray1<f64>>)> {
    let offset = offset.unwrap_or(0.0);
    let duration = duration.unwrap_or(MEASURE_DURATION);
    let settle = settle.unwrap_or(MEASURE_SETTLE);
    let dt = dt.unwrap_or(shoal_sim2d::scenario::DEFAULT_DT);
    let m = py
        .detach(|| {
            let table = shoal_sim2d::default_speed_table()?;
            shoal_sim2d::measure::measure(
                &FishParams::default(),
                &table,
                freq,
                offset,
                duration,
                settle,
                dt,
            )
        })
        .map_err(to_py)?;
    Ok((
        m.speed,
        m.radius,
        m.yaw_rate,
        m.joint_amplitudes.to_vec().into_pyarray(py),
    ))
}

/// The tuning settings of `shoal tune` (`TuneSettings::default()`) with
/// the given values replaced; `duration` also sets the settling time to
/// its half. Validated (frequencies, swarm, servo limit) by the caller's
/// first use.
#[allow(clippy::too_many_arguments)]
fn tune_settings(
    freqs: Option<Vec<f64>>,
    particles: Option<usize>,
    iterations: Option<usize>,
    duration: Option<f64>,
    seed: Option<u64>,
    servo_tracking: Option<f64>,
    servo_limit_freq: Option<f64>,
) -> PyResult<TuneSettings> {
    let mut s = TuneSettings::default();
    if let Some(v) = freqs {
        s.freqs = v;
    }
    if let Some(v) = particles {
        s.particles = v;
    }
    if let Some(v) = iterations {
        s.iterations = v;
    }
    if let Some(v) = duration {
        if !(v.is_finite() && v > 0.0) {
            return Err(errors::parameter(format!(
                "duration = {v}: must be finite and > 0"
            )));
        }
        s.set_duration(v);
    }
    if let Some(v) = seed {
        s.seed = v;
    }
    if let Some(v) = servo_tracking {
        s.servo_tracking = v;
    }
    if let Some(v) = servo_limit_freq {
        s.servo_limit_freq = v;
    }
    s.validate().map_err(to_py)?;
    Ok(s)
}

fn row_dict<'py>(py: Python<'py>, r: &TunedRow) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("freq", r.freq)?;
    d.set_item("amplitudes", r.amplitudes.to_vec())?;
    d.set_item("biases", r.biases.to_vec())?;
    d.set_item("speed", r.speed)?;
    d.set_item("history", r.history.clone())?;
    Ok(d)
}

/// APSO gait tuning on the simulator (section 3.2), as `shoal tune`: one
/// row per frequency (freq, amplitudes, biases, speed, history). Defaults:
/// `TuneSettings::default()` (0.5 to 3.0 Hz in 0.25 steps, 10 particles,
/// 12 iterations, 8 s per evaluation, seed 1, servo limit 0.85 at 2.5 Hz).
/// GIL released; not interruptible (each frequency is one search).
#[pyfunction]
#[pyo3(signature = (*, freqs=None, particles=None, iterations=None, duration=None, seed=None, servo_tracking=None, servo_limit_freq=None))]
#[allow(clippy::too_many_arguments)]
fn sim_tune<'py>(
    py: Python<'py>,
    freqs: Option<Vec<f64>>,
    particles: Option<usize>,
    iterations: Option<usize>,
    duration: Option<f64>,
    seed: Option<u64>,
    servo_tracking: Option<f64>,
    servo_limit_freq: Option<f64>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let s = tune_settings(
        freqs,
        particles,
        iterations,
        duration,
        seed,
        servo_tracking,
        servo_limit_freq,
    )?;
    let rows = py
        .detach(|| tune::tune(&FishParams::default(), &s, &|_| {}))
        .map_err(to_py)?;
    rows.iter().map(|r| row_dict(py, r)).collect()
}

/// The searches of a tuning run driven from Python (a distributed tune):
/// `pending()` lists the swarms to measure, `tell(k, speeds)` gives
/// frequency k's speeds, `rows()` the result once all are finished. The
/// same settings give `sim_tune`'s rows bit for bit.
#[pyclass(module = "shoal._shoal")]
struct SimTune {
    settings: TuneSettings,
    searches: Vec<tune::FrequencySearch>,
}

#[pymethods]
impl SimTune {
    /// The searches of `sim_tune` with the same settings (this computes
    /// the servo limit: a few seconds of simulation, GIL released).
    #[new]
    #[pyo3(signature = (*, freqs=None, particles=None, iterations=None, duration=None, seed=None, servo_tracking=None, servo_limit_freq=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        freqs: Option<Vec<f64>>,
        particles: Option<usize>,
        iterations: Option<usize>,
        duration: Option<f64>,
        seed: Option<u64>,
        servo_tracking: Option<f64>,
        servo_limit_freq: Option<f64>,
    ) -> PyResult<Self> {
        let settings = tune_settings(
            freqs,
            particles,
            iterations,
            duration,
            seed,
            servo_tracking,
            servo_limit_freq,
        )?;
        let searches = py
            .detach(|| tune::searches(&FishParams::default(), &settings))
            .map_err(to_py)?;
        Ok(Self { settings, searches })
    }

    /// What a unit needs to evaluate a gait: duration, settle, dt.
    fn evaluation(&self) -> (f64, f64, f64) {
        (
            self.settings.duration,
            self.settings.settle,
            self.settings.dt,
        )
    }

    /// The swarms waiting for their speeds: (frequency index, iteration,
    /// freq, positions) for every unfinished frequency.
    fn pending(&self) -> Vec<(usize, usize, f64, Vec<Vec<f64>>)> {
        self.searches
            .iter()
            .enumerate()
            .filter_map(|(k, f)| {
                let x = f.search.positions()?;
                let d = f.search.settings().bounds.len();
                Some((
                    k,
                    f.search.iteration(),
                    f.freq,
                    x.chunks_exact(d).map(<[f64]>::to_vec).collect(),
                ))
            })
            .collect()
    }

    /// Frequency k's speeds for its pending swarm (one per particle).
    fn tell(&mut self, k: usize, speeds: Vec<f64>) -> PyResult<()> {
        let n = self.searches.len();
        let f = self
            .searches
            .get_mut(k)
            .ok_or_else(|| errors::parameter(format!("k = {k}: there are {n} frequencies")))?;
        f.search
            .tell(&speeds)
            .map_err(|e| errors::parameter(e.to_string()))
    }

    /// The rows once every search is finished (as `sim_tune`).
    fn rows<'py>(&self, py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
        self.searches
            .iter()
            .map(|f| {
                let r = f.search.result().ok_or_else(|| {
                    errors::parameter(format!("the search at {} Hz is not finished", f.freq))
                })?;
                row_dict(py, &tune::tuned_row(f.freq, &r))
            })
            .collect()
    }
}

/// The simulated speed of each gait (R1, R2, R3, phi12, phi13) at `freq`,
/// the fitness of `sim_tune` (`tune::gait_speed`), GIL released.
#[pyfunction]
fn sim_gait_speeds(
    py: Python<'_>,
    freq: f64,
    positions: Vec<Vec<f64>>,
    duration: f64,
    settle: f64,
    dt: f64,
) -> PyResult<Vec<f64>> {
    let s = TuneSettings {
        duration,
        settle,
        dt,
        ..TuneSettings::default()
    };
    py.detach(|| {
        positions
            .iter()
            .map(|x| tune::gait_speed(&FishParams::default(), freq, x, &s))
            .collect::<Result<Vec<f64>, SimError>>()
    })
    .map_err(to_py)
}

/// The shipped scenario files' default (the `cargo run` demo), as TOML.
#[pyfunction]
fn sim_default_scenario() -> &'static str {
    include_str!("../../scenarios/default.toml")
}

/// The shipped formation scenario (scenarios/formation.toml), as TOML.
#[pyfunction]
fn sim_formation_scenario() -> &'static str {
    include_str!("../../scenarios/formation.toml")
}

/// Writes a built scenario as TOML (validated when it is run, as a file
/// is, so that a bad value is an error naming its line).
fn scenario_toml(s: &Scenario) -> PyResult<String> {
    s.to_toml().map_err(to_py)
}

/// A swim or turn scenario (one fish in open water under one constant
/// command, `Scenario::single`) as TOML; what is not given keeps its
/// default: swim 2.5 Hz, X = 0, for a scenario file's duration (20 s, as
/// `shoal sim swim`); turn 1 Hz, X = 1 rad, 30 s (Fig. 3.7); the
/// simulator's seed (1) and dt (1 ms).
#[pyfunction]
#[pyo3(signature = (kind, *, freq=None, offset=None, duration=None, seed=None, dt=None))]
fn sim_single_scenario(
    kind: &str,
    freq: Option<f64>,
    offset: Option<f64>,
    duration: Option<f64>,
    seed: Option<u64>,
    dt: Option<f64>,
) -> PyResult<String> {
    let (kind, d) = match kind {
        "swim" => (SimKind::Swim, shoal_sim2d::scenario::SWIM_DEFAULTS),
        "turn" => (SimKind::Turn, shoal_sim2d::scenario::TURN_DEFAULTS),
        other => {
            return Err(errors::parameter(format!(
                "kind {other:?}: expected \"swim\" or \"turn\""
            )));
        }
    };
    let mut s = Scenario::single(
        kind,
        freq.unwrap_or(d.freq),
        offset.unwrap_or(d.offset),
        duration.unwrap_or(d.duration),
    );
    if let Some(v) = seed {
        s.seed = v;
    }
    if let Some(v) = dt {
        s.dt = v;
    }
    scenario_toml(&s)
}

/// The obstacle experiment of section 6.3 (`Scenario::obstacle`, the
/// thesis tank) as TOML; what is not given keeps the simulator's defaults
/// (`ObstacleScenario::default()`: 5 fish, obstacle 1, 100 tasks; seed 1;
/// dt `shoal_sim2d::scenario::OBSTACLE_DT`, the obstacle scenarios' 2 ms, as
/// `shoal sim obstacle`).
#[pyfunction]
#[pyo3(signature = (*, fish=None, number=None, tasks=None, seed=None, fixed_pushers=None, dt=None))]
fn sim_obstacle_scenario(
    fish: Option<usize>,
    number: Option<u8>,
    tasks: Option<usize>,
    seed: Option<u64>,
    fixed_pushers: Option<usize>,
    dt: Option<f64>,
) -> PyResult<String> {
    let mut o = ObstacleScenario::default();
    if let Some(v) = fish {
        o.fish = v;
    }
    if let Some(v) = number {
        o.number = v;
    }
    if let Some(v) = tasks {
        o.tasks = v;
    }
    o.fixed_pushers = fixed_pushers;
    let defaults = Scenario::single(SimKind::Obstacle, 0.0, 0.0, 0.0);
    let mut s = Scenario::obstacle(o, seed.unwrap_or(defaults.seed));
    s.dt = dt.unwrap_or(shoal_sim2d::scenario::OBSTACLE_DT);
    scenario_toml(&s)
}

/// The formation scenario of section 4.3 (`Scenario::formation` with
/// `FormationScenario::default()`, a 10 m flume) as TOML; what is not given
/// keeps the simulator's defaults.
#[pyfunction]
#[pyo3(signature = (*, diamond=None, gamma=None, duration=None, freq=None, bits=None, delay=None, rate=None, coupling=None, coupling_start=None, loss=None, estimator=None, initial_phases=None, tank_length=None, seed=None, dt=None, log_period=None))]
#[allow(clippy::too_many_arguments)]
fn sim_formation_scenario_toml(
    diamond: Option<Vec<usize>>,
    gamma: Option<f64>,
    duration: Option<f64>,
    freq: Option<f64>,
    bits: Option<u32>,
    delay: Option<f64>,
    rate: Option<f64>,
    coupling: Option<bool>,
    coupling_start: Option<f64>,
    loss: Option<f64>,
    estimator: Option<String>,
    initial_phases: Option<Vec<f64>>,
    tank_length: Option<f64>,
    seed: Option<u64>,
    dt: Option<f64>,
    log_period: Option<f64>,
) -> PyResult<String> {
    let mut f = FormationScenario::default();
    if let Some(v) = diamond {
        f.diamond = v;
    }
    if let Some(v) = gamma {
        f.gamma = v;
    }
    if let Some(v) = freq {
        f.freq = v;
    }
    if let Some(v) = bits {
        f.bits = v;
    }
    if let Some(v) = delay {
        f.delay = v;
    }
    if let Some(v) = rate {
        f.rate = v;
    }
    if let Some(v) = coupling {
        f.coupling = v;
    }
    if let Some(v) = coupling_start {
        f.coupling_start = v;
    }
    if let Some(v) = loss {
        f.loss = v;
    }
    if let Some(v) = estimator {
        f.estimator =
            serde_json::from_value(serde_json::Value::String(v.clone())).map_err(|_| {
                errors::parameter(format!(
                    "estimator {v:?}: expected \"hold\", \"arrival\" or \"sample\""
                ))
            })?;
    }
    f.initial_phases = initial_phases;
    // The defaults a scenario file gets (duration 20 s, seed 1).
    let mut s = Scenario::formation(
        f,
        duration.unwrap_or(shoal_sim2d::scenario::DEFAULT_DURATION),
        seed.unwrap_or(shoal_sim2d::scenario::DEFAULT_SEED),
    );
    if let (Some(v), Some(t)) = (tank_length, s.tank.as_mut()) {
        t.length = v;
    }
    if let Some(v) = dt {
        s.dt = v;
    }
    if let Some(v) = log_period {
        s.log_period = v;
    }
    scenario_toml(&s)
}

/// Parses and validates scenario TOML and writes it back in full (every
/// default spelled out): two texts of the same scenario give the same text.
#[pyfunction]
#[pyo3(signature = (toml, file = "<string>"))]
fn sim_normalize_scenario(toml: &str, file: &str) -> PyResult<String> {
    let s = Scenario::from_toml_str(toml, file).map_err(to_py)?;
    scenario_toml(&s)
}

/// Registers the simulator's functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sim_single_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim_obstacle_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim_formation_scenario_toml, m)?)?;
    m.add_function(wrap_pyfunction!(sim_normalize_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim_run, m)?)?;
    m.add_function(wrap_pyfunction!(sim_check, m)?)?;
    m.add_function(wrap_pyfunction!(sim_tune, m)?)?;
    m.add_function(wrap_pyfunction!(sim_gait_speeds, m)?)?;
    m.add_class::<SimTune>()?;
    m.add_function(wrap_pyfunction!(sim_measure, m)?)?;
    m.add_function(wrap_pyfunction!(sim_default_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(sim_formation_scenario, m)?)?;
    Ok(())
}
