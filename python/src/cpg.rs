//! Bindings of shoal-cpg (thesis ch. 3): the CPG models, `cpg_simulate`
//! (the same function as `shoal cpg`), the transition layer, the servo map
//! and APSO with a Python callable as fitness.

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use shoal_cpg::apso::{Apso, ApsoError, Goal};
use shoal_cpg::dynamic::{self, DynCommand, DynCpg, DynState, Model, Schedule, ScheduleItem};
use shoal_cpg::{
    CpgError, Gains, IjspeertParams, ModelSpec, ModelSpecError, ServoMap, SpeedTable,
    TransitionLayer,
};

use crate::errors::{self, Kind};

/// Converts a core error into the `shoal.errors` hierarchy.
/// Parse errors (files, schedules that cannot be read) become `ParseError`,
/// everything else `ParameterError` (both are `ValueError`s).
fn err(e: CpgError) -> PyErr {
    let mut root = &e;
    while let CpgError::Schedule { source, .. } = root {
        root = source;
    }
    match root {
        CpgError::Parse(_) => errors::error(Kind::Parse, e.to_string()),
        _ => errors::parameter(e.to_string()),
    }
}

/// The model's keyword settings (`CpgModel(...)`, `cpg_simulate(...)`).
#[derive(Default)]
struct ModelArgs {
    method: Option<String>,
    alpha: Option<f64>,
    beta: Option<f64>,
    mu: Option<f64>,
    a_r: Option<f64>,
    a_x: Option<f64>,
    coupling: Option<f64>,
}

/// Parses `model` (and `method`) into shoal-cpg's [`ModelSpec`], the same
/// parser as `shoal cpg`'s, so that e.g. Ijspeert with the exact method is
/// the same error; then applies the model's constants.
fn model_from(model: &str, a: &ModelArgs) -> PyResult<Model> {
    let text = match &a.method {
        Some(m) if model.contains(':') => {
            return Err(errors::parameter(format!(
                "give the method either in model ({model:?}) or as method={m:?}, not both"
            )));
        }
        Some(m) => format!("{model}:{m}"),
        None => model.to_string(),
    };
    let spec: ModelSpec = text
        .parse()
        .map_err(|e: ModelSpecError| errors::parameter(format!("model {text:?}: {e}")))?;
    match spec {
        ModelSpec::Linear { method } => {
            if a.a_r.is_some() || a.a_x.is_some() || a.coupling.is_some() {
                return Err(errors::parameter(
                    "a_r, a_x and coupling apply to model=\"ijspeert\" only",
                ));
            }
            Ok(method.model(Gains {
                alpha: a.alpha,
                beta: a.beta,
                mu: a.mu,
            }))
        }
        ModelSpec::Ijspeert { method } => {
            if a.alpha.is_some() || a.beta.is_some() || a.mu.is_some() {
                return Err(errors::parameter(
                    "alpha, beta and mu apply to model=\"linear\" only",
                ));
            }
            let d = IjspeertParams::<f64>::default();
            let p = IjspeertParams {
                a_r: a.a_r.unwrap_or(d.a_r),
                a_x: a.a_x.unwrap_or(d.a_x),
                w: a.coupling.unwrap_or(d.w),
            };
            p.validate().map_err(err)?;
            Ok(method.model(p))
        }
    }
}

fn layer_from(
    speed_table: Option<&str>,
    max_direction: Option<f64>,
) -> PyResult<TransitionLayer<f64>> {
    let table = match speed_table {
        Some(p) => SpeedTable::load(p).map_err(err)?,
        None => SpeedTable::thesis(),
    };
    let layer = TransitionLayer::new(table);
    match max_direction {
        Some(m) => layer.with_max_direction(m).map_err(err),
        None => Ok(layer),
    }
}

fn item_from_dict(d: &Bound<'_, PyDict>) -> PyResult<ScheduleItem> {
    let mut item = ScheduleItem::default();
    for (k, v) in d.iter() {
        let key: String = k.extract()?;
        match key.as_str() {
            "t" => item.t = v.extract()?,
            "freq" => item.freq = v.extract()?,
            "amplitudes" => item.amplitudes = v.extract()?,
            "biases" => item.biases = v.extract()?,
            "offsets" => item.offsets = v.extract()?,
            "direction" => item.direction = v.extract()?,
            "clamp" => item.clamp = v.extract()?,
            other => {
                return Err(errors::error(
                    Kind::Parse,
                    format!(
                        "unknown schedule key {other:?} (expected t, freq, amplitudes, biases, offsets, direction, clamp)"
                    ),
                ));
            }
        }
    }
    if !d.contains("t")? || !d.contains("freq")? {
        return Err(errors::error(
            Kind::Parse,
            "each schedule entry needs \"t\" and \"freq\"",
        ));
    }
    Ok(item)
}

/// `(t, theta)` arrays of a simulation.
type TimeSeries<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, numpy::PyArray2<f64>>);

/// `cpg_simulate`'s run when not given: duration and time step, s (as
/// `shoal cpg --duration --dt`).
const SIMULATE_DURATION: f64 = 10.0;
const SIMULATE_DT: f64 = 1e-3;

/// Runs a CPG from the zero state under a schedule (list of dicts with t,
/// freq, amplitudes, biases, offsets, direction, clamp) and returns
/// `(t, theta)`; the numbers are those of `shoal cpg` with the same
/// arguments (same core function). Duration 10 s and dt 1 ms unless given.
#[pyfunction]
#[pyo3(signature = (model, schedule, duration=None, dt=None, *, method=None, alpha=None, beta=None, mu=None, a_r=None, a_x=None, coupling=None, speed_table=None))]
#[allow(clippy::too_many_arguments)]
fn cpg_simulate<'py>(
    py: Python<'py>,
    model: &str,
    schedule: Vec<Bound<'py, PyDict>>,
    duration: Option<f64>,
    dt: Option<f64>,
    method: Option<String>,
    alpha: Option<f64>,
    beta: Option<f64>,
    mu: Option<f64>,
    a_r: Option<f64>,
    a_x: Option<f64>,
    coupling: Option<f64>,
    speed_table: Option<String>,
) -> PyResult<TimeSeries<'py>> {
    let args = ModelArgs {
        method,
        alpha,
        beta,
        mu,
        a_r,
        a_x,
        coupling,
    };
    let model = model_from(model, &args)?;
    let duration = duration.unwrap_or(SIMULATE_DURATION);
    let dt = dt.unwrap_or(SIMULATE_DT);
    let layer = layer_from(speed_table.as_deref(), None)?;
    let items = schedule
        .iter()
        .map(item_from_dict)
        .collect::<PyResult<Vec<_>>>()?;
    let schedule = Schedule::from_items(items, &layer).map_err(err)?;
    let sim = py
        .detach(|| dynamic::simulate(&model, &schedule, duration, dt))
        .map_err(err)?;
    let rows = sim.len();
    let n = sim.joints;
    let t = PyArray1::from_vec(py, sim.t);
    let theta = PyArray1::from_vec(py, sim.theta).reshape([rows, n])?;
    Ok((t, theta))
}

/// Loads a TOML schedule file through the transition layer and returns it
/// as a list of dicts (t, freq, amplitudes, biases, offsets).
#[pyfunction]
#[pyo3(signature = (path, speed_table=None))]
fn cpg_load_schedule<'py>(
    py: Python<'py>,
    path: &str,
    speed_table: Option<String>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let layer = layer_from(speed_table.as_deref(), None)?;
    let s = Schedule::load(path, &layer).map_err(err)?;
    s.entries()
        .iter()
        .map(|e| {
            let d = command_dict(py, &e.command)?;
            d.set_item("t", e.t)?;
            Ok(d)
        })
        .collect()
}

/// A CPG of run-time joint count (the linear CPG or Ijspeert's).
#[pyclass(module = "shoal._shoal", name = "CpgModel")]
pub struct CpgModel {
    inner: Box<dyn DynCpg>,
    spec: ModelSpec,
}

fn dyn_command(
    freq: f64,
    amplitudes: Vec<f64>,
    biases: Vec<f64>,
    offsets: Option<Vec<f64>>,
) -> PyResult<DynCommand> {
    let n = amplitudes.len();
    let offsets = offsets.unwrap_or_else(|| vec![0.0; n]);
    DynCommand::new(freq, amplitudes, offsets, biases).map_err(err)
}

fn arr<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

#[pymethods]
impl CpgModel {
    #[new]
    #[pyo3(signature = (model, freq, amplitudes, biases, offsets=None, *, method=None, alpha=None, beta=None, mu=None, a_r=None, a_x=None, coupling=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &str,
        freq: f64,
        amplitudes: Vec<f64>,
        biases: Vec<f64>,
        offsets: Option<Vec<f64>>,
        method: Option<String>,
        alpha: Option<f64>,
        beta: Option<f64>,
        mu: Option<f64>,
        a_r: Option<f64>,
        a_x: Option<f64>,
        coupling: Option<f64>,
    ) -> PyResult<Self> {
        let args = ModelArgs {
            method,
            alpha,
            beta,
            mu,
            a_r,
            a_x,
            coupling,
        };
        let m = model_from(model, &args)?;
        let cmd = dyn_command(freq, amplitudes, biases, offsets)?;
        Ok(Self {
            inner: dynamic::new_dyn(&m, &cmd).map_err(err)?,
            spec: m.spec(),
        })
    }

    /// "linear" or "ijspeert".
    #[getter]
    fn model(&self) -> &'static str {
        self.spec.model_name()
    }

    /// "exact" or "rk4".
    #[getter]
    fn method(&self) -> &'static str {
        self.spec.method_name()
    }

    /// Joint count N.
    #[getter]
    fn joints(&self) -> usize {
        self.inner.joints()
    }

    /// Time since construction (s).
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Replaces the inputs (step change; the state stays continuous).
    #[pyo3(signature = (freq, amplitudes, biases, offsets=None))]
    fn set_command(
        &mut self,
        freq: f64,
        amplitudes: Vec<f64>,
        biases: Vec<f64>,
        offsets: Option<Vec<f64>>,
    ) -> PyResult<()> {
        let cmd = dyn_command(freq, amplitudes, biases, offsets)?;
        self.inner.set_command(&cmd).map_err(err)
    }

    /// The current inputs as a dict (freq, amplitudes, biases, offsets).
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        command_dict(py, &self.inner.command())
    }

    /// Advances `steps` steps of `dt` s, with an optional constant
    /// phase-velocity correction (rad/s per joint, zero-order hold).
    #[pyo3(signature = (dt, steps=1, correction=None))]
    fn step(
        &mut self,
        dt: f64,
        steps: usize,
        correction: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<()> {
        match correction {
            None => {
                for _ in 0..steps {
                    self.inner.step(dt).map_err(err)?;
                }
            }
            Some(c) => {
                let c = c.as_slice()?.to_vec();
                for _ in 0..steps {
                    self.inner.step_corrected(dt, &c).map_err(err)?;
                }
            }
        }
        Ok(())
    }

    /// Outputs theta_i (rad).
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.inner.theta())
    }

    /// Output rates theta_i' (rad/s).
    #[getter]
    fn theta_dot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.inner.theta_dot())
    }

    /// Phases phi_i (rad).
    #[getter]
    fn phases<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.inner.state().phi)
    }

    /// Phase velocities phi_i' (rad/s).
    #[getter]
    fn phase_velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.inner.state().dphi)
    }

    /// Amplitudes r_i (rad).
    #[getter]
    fn amplitudes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.inner.state().r)
    }

    /// Offsets x_i (rad).
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, &self.inner.state().x)
    }

    /// The state as a dict of arrays r, dr, x, dx, phi, dphi.
    fn get_state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.state();
        let d = PyDict::new(py);
        d.set_item("r", arr(py, &s.r))?;
        d.set_item("dr", arr(py, &s.dr))?;
        d.set_item("x", arr(py, &s.x))?;
        d.set_item("dx", arr(py, &s.dx))?;
        d.set_item("phi", arr(py, &s.phi))?;
        d.set_item("dphi", arr(py, &s.dphi))?;
        Ok(d)
    }

    /// Replaces the state (each of r, dr, x, dx, phi, dphi of length N).
    fn set_state(
        &mut self,
        r: Vec<f64>,
        dr: Vec<f64>,
        x: Vec<f64>,
        dx: Vec<f64>,
        phi: Vec<f64>,
        dphi: Vec<f64>,
    ) -> PyResult<()> {
        self.inner
            .set_state(&DynState {
                r,
                dr,
                x,
                dx,
                phi,
                dphi,
            })
            .map_err(err)
    }
}

fn command_dict<'py>(py: Python<'py>, c: &DynCommand) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("freq", c.freq)?;
    d.set_item("amplitudes", c.amplitudes.clone())?;
    d.set_item("biases", c.biases.clone())?;
    d.set_item("offsets", c.offsets.clone())?;
    Ok(d)
}

/// The transition layer (section 3.1.4) over a speed table.
#[pyclass(module = "shoal._shoal", name = "CpgTransitionLayer")]
pub struct CpgTransitionLayer {
    inner: TransitionLayer<f64>,
}

#[pymethods]
impl CpgTransitionLayer {
    #[new]
    #[pyo3(signature = (speed_table=None, max_direction=None))]
    fn new(speed_table: Option<String>, max_direction: Option<f64>) -> PyResult<Self> {
        Ok(Self {
            inner: layer_from(speed_table.as_deref(), max_direction)?,
        })
    }

    /// A layer over a table given as TOML text.
    #[staticmethod]
    fn from_toml(text: &str) -> PyResult<Self> {
        Ok(Self {
            inner: TransitionLayer::new(SpeedTable::from_toml_str(text).map_err(err)?),
        })
    }

    /// The CPG inputs for (freq, direction): a dict freq, amplitudes, biases, offsets.
    fn command<'py>(
        &self,
        py: Python<'py>,
        freq: f64,
        direction: f64,
    ) -> PyResult<Bound<'py, PyDict>> {
        let c = self.inner.command(freq, direction).map_err(err)?;
        command_dict(py, &DynCommand::from_fixed(&c))
    }

    /// Like `command`, clamping out-of-range values; returns (command, clamped)
    /// with clamped a dict of the requested values that were clamped.
    fn command_clamped<'py>(
        &self,
        py: Python<'py>,
        freq: f64,
        direction: f64,
    ) -> PyResult<(Bound<'py, PyDict>, Bound<'py, PyDict>)> {
        let (c, cl) = self.inner.command_clamped(freq, direction).map_err(err)?;
        let d = PyDict::new(py);
        if let Some(f) = cl.freq {
            d.set_item("freq", f)?;
        }
        if let Some(x) = cl.direction {
            d.set_item("direction", x)?;
        }
        Ok((command_dict(py, &DynCommand::from_fixed(&c))?, d))
    }

    /// The interpolated table row at `freq`: (amplitudes, biases).
    fn lookup(&self, freq: f64) -> PyResult<(Vec<f64>, Vec<f64>)> {
        let r = self.inner.table().lookup(freq).map_err(err)?;
        Ok((r.amplitudes.to_vec(), r.biases.to_vec()))
    }

    /// The table rows: list of (freq, amplitudes, biases, provenance).
    fn rows(&self) -> Vec<(f64, Vec<f64>, Vec<f64>, String)> {
        self.inner
            .table()
            .rows()
            .iter()
            .map(|r| {
                (
                    r.freq,
                    r.amplitudes.to_vec(),
                    r.biases.to_vec(),
                    format!("{:?}", r.provenance).to_lowercase(),
                )
            })
            .collect()
    }

    /// The frequency range of the table (Hz).
    #[getter]
    fn freq_range(&self) -> (f64, f64) {
        self.inner.table().range()
    }

    /// The bound on |X| (rad).
    #[getter]
    fn max_direction(&self) -> f64 {
        self.inner.max_direction()
    }

    /// The table as TOML text.
    fn to_toml(&self) -> String {
        self.inner.table().to_toml_string()
    }
}

/// The (t, nu, X, name) commands of the Fig. 3.5 sequence.
#[pyfunction]
fn cpg_fig35_commands() -> Vec<(f64, f64, f64, String)> {
    Schedule::FIG_3_5
        .iter()
        .map(|(t, f, x, n)| (*t, *f, *x, (*n).to_string()))
        .collect()
}

/// Maps joint angles to servo pulse widths (us) with saturation; the
/// settings not given are those of `ServoMap::default()` (1500 us centre,
/// 1800/pi us/rad, 600-2400 us).
#[pyfunction]
#[pyo3(signature = (theta, *, center_us=None, us_per_rad=None, min_us=None, max_us=None))]
fn cpg_servo_pulses(
    theta: Vec<f64>,
    center_us: Option<f64>,
    us_per_rad: Option<f64>,
    min_us: Option<f64>,
    max_us: Option<f64>,
) -> PyResult<(Vec<f64>, Vec<bool>)> {
    let d = ServoMap::<f64>::default();
    let map = ServoMap::new(
        center_us.unwrap_or(d.center_us),
        us_per_rad.unwrap_or(d.us_per_rad),
        min_us.unwrap_or(d.min_us),
        max_us.unwrap_or(d.max_us),
    )
    .map_err(err)?;
    let mut w = Vec::with_capacity(theta.len());
    let mut s = Vec::with_capacity(theta.len());
    for th in theta {
        let p = map.pulse(th).map_err(err)?;
        w.push(p.width_us);
        s.push(p.saturated);
    }
    Ok((w, s))
}

/// APSO (section 3.2) with a Python callable `fitness(position) -> float`;
/// exceptions raised by the callable propagate unchanged. Settings left at
/// None keep shoal-cpg's defaults (`Apso::new`, the thesis's values).
#[pyfunction]
#[pyo3(signature = (fitness, bounds, *, particles=None, iterations=None, c1=None, c2=None, w0=None, repeats=None, velocity_limit=None, maximize=None, seed=None))]
#[allow(clippy::too_many_arguments)]
fn apso_optimize<'py>(
    py: Python<'py>,
    fitness: Bound<'py, PyAny>,
    bounds: Vec<(f64, f64)>,
    particles: Option<usize>,
    iterations: Option<usize>,
    c1: Option<f64>,
    c2: Option<f64>,
    w0: Option<f64>,
    repeats: Option<usize>,
    velocity_limit: Option<f64>,
    maximize: Option<bool>,
    seed: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut apso = Apso::new(bounds);
    if let Some(v) = particles {
        apso.particles = v;
    }
    if let Some(v) = iterations {
        apso.iterations = v;
    }
    if let Some(v) = c1 {
        apso.c1 = v;
    }
    if let Some(v) = c2 {
        apso.c2 = v;
    }
    if let Some(v) = w0 {
        apso.w0 = v;
    }
    if let Some(v) = repeats {
        apso.repeats = v;
    }
    if let Some(v) = velocity_limit {
        apso.velocity_limit = v;
    }
    if let Some(v) = maximize {
        apso.goal = if v { Goal::Maximize } else { Goal::Minimize };
    }
    if let Some(v) = seed {
        apso.seed = v;
    }
    let result = apso.run(|x: &[f64]| -> PyResult<f64> {
        py.check_signals()?;
        fitness
            .call1((PyArray1::from_slice(py, x),))?
            .extract::<f64>()
    });
    let r = match result {
        Ok(r) => r,
        Err(ApsoError::Fitness(e)) => return Err(e),
        Err(ApsoError::Settings(e)) => return Err(err(e)),
        Err(e @ ApsoError::NonFinite { .. }) => return Err(errors::parameter(e.to_string())),
    };
    let d = PyDict::new(py);
    d.set_item("best_position", arr(py, &r.best_position))?;
    d.set_item("best_fitness", r.best_fitness)?;
    d.set_item("best_iteration", r.best_iteration)?;
    d.set_item("evaluations", r.evaluations)?;
    let h = PyDict::new(py);
    h.set_item(
        "iteration",
        r.history.iter().map(|x| x.iteration).collect::<Vec<_>>(),
    )?;
    h.set_item(
        "inertia",
        arr(py, &r.history.iter().map(|x| x.inertia).collect::<Vec<_>>()),
    )?;
    h.set_item(
        "best",
        arr(py, &r.history.iter().map(|x| x.best).collect::<Vec<_>>()),
    )?;
    h.set_item(
        "mean",
        arr(py, &r.history.iter().map(|x| x.mean).collect::<Vec<_>>()),
    )?;
    d.set_item("history", h)?;
    Ok(d)
}

/// Registers the CPG names in the native module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CpgModel>()?;
    m.add_class::<CpgTransitionLayer>()?;
    m.add_function(wrap_pyfunction!(cpg_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(cpg_fig35_commands, m)?)?;
    m.add_function(wrap_pyfunction!(cpg_load_schedule, m)?)?;
    m.add_function(wrap_pyfunction!(cpg_servo_pulses, m)?)?;
    m.add_function(wrap_pyfunction!(apso_optimize, m)?)?;
    Ok(())
}
