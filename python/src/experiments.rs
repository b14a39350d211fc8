//! Bindings of the simulator's experiments of issues 18 and 19: the vortex
//! phase-matching sweep (`kind = "phase_matching"`), the formation energy
//! comparison (`kind = "formation_energy"`) and the fish-agent sweeps
//! (`shoal sim states | informed | leadership`). Each runs the same Rust
//! function as the CLI with the GIL released, interruptible (Ctrl-C) and
//! reporting its fraction done to an optional Python callable, on a rayon
//! pool of `threads` threads (results identical for every count), and
//! returns what the CLI's `--json` prints, as Python objects (pythonize:
//! every f64 bit for bit).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use pyo3::prelude::*;
use pyo3::types::{PyAny, PyDict};
use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::errors::{self, Kind};
use crate::interrupt::{self, Fraction};
use shoal_sim2d::agents::leadership::{self, LeadershipSettings};
use shoal_sim2d::agents::states::{self, Space, SweepSettings};
use shoal_sim2d::agents::tank::{self, ShoalScenario};
use shoal_sim2d::run::{Flow, Monitor, RunOutput};
use shoal_sim2d::{Kind as SimKind, Scenario, SimError};

fn to_py(e: SimError) -> PyErr {
    match e {
        SimError::Scenario { .. } => errors::error(Kind::Parse, e.to_string()),
        _ => errors::parameter(e.to_string()),
    }
}

/// Most worker threads (as `--threads` of the CLI).
const MAX_THREADS: usize = 1024;

/// A run's monitor: records the fraction done, stops once cancelled.
struct Watch<'a> {
    cancel: &'a AtomicBool,
    fraction: &'a Fraction,
}

impl Monitor for Watch<'_> {
    fn tick(&mut self, _: &RunOutput, fraction: f64) -> Flow {
        self.fraction.set(fraction);
        if self.cancel.load(Ordering::Relaxed) {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }
}

/// Runs `f` on a pool of `threads` threads (None: rayon's global pool),
/// GIL released, interruptible, reporting to `progress`.
fn on_pool<R: Send>(
    py: Python<'_>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
    f: impl FnOnce(&Arc<AtomicBool>, &Fraction) -> Result<R, SimError> + Send,
) -> PyResult<R> {
    let pool = match threads {
        Some(t) if t == 0 || t > MAX_THREADS => {
            return Err(errors::parameter(format!(
                "threads = {t}: must be in 1..={MAX_THREADS}"
            )));
        }
        Some(t) => Some(
            rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .map_err(|e| errors::parameter(format!("threads = {t}: {e}")))?,
        ),
        None => None,
    };
    let out = interrupt::run_with_progress(py, progress, |cancel, fraction| match &pool {
        Some(p) => p.install(|| f(cancel, fraction)),
        None => f(cancel, fraction),
    })?;
    out.map_err(to_py)
}

/// `section` with the keys of `overrides` replaced (through serde, so that
/// an unknown key or a value of the wrong type is an error naming it).
fn merged<T: Serialize + DeserializeOwned + Clone>(
    py: Python<'_>,
    section: &T,
    overrides: Option<&Bound<'_, PyDict>>,
    name: &str,
) -> PyResult<T> {
    let Some(o) = overrides else {
        return Ok(section.clone());
    };
    let base = pythonize::pythonize(py, section)
        .map_err(|e| errors::parameter(format!("[{name}]: {e}")))?;
    let d = base
        .cast_into::<PyDict>()
        .map_err(|_| errors::parameter(format!("[{name}] is not a table")))?;
    for (k, v) in o.iter() {
        d.set_item(k, v)?;
    }
    pythonize::depythonize(d.as_any()).map_err(|e| errors::parameter(format!("[{name}]: {e}")))
}

/// A scenario of `kind` from TOML text (None: `default`), its top-level
/// `duration`, `dt`, `seed` and `[wake]` keys replaced when given.
#[allow(clippy::too_many_arguments)]
fn experiment_scenario(
    py: Python<'_>,
    toml: Option<&str>,
    file: &str,
    default: &str,
    kind: SimKind,
    duration: Option<f64>,
    dt: Option<f64>,
    seed: Option<u64>,
    wake: Option<&Bound<'_, PyDict>>,
) -> PyResult<Scenario> {
    let mut s = Scenario::from_toml_str(toml.unwrap_or(default), file).map_err(to_py)?;
    if s.kind != kind {
        return Err(errors::parameter(format!(
            "the scenario's kind is {:?}: expected {kind:?}",
            s.kind
        )));
    }
    if let Some(v) = duration {
        s.duration = v;
    }
    if let Some(v) = dt {
        s.dt = v;
    }
    if let Some(v) = seed {
        s.seed = v;
    }
    if let Some(w) = wake {
        let base = s.wake.clone().unwrap_or_default();
        s.wake = Some(merged(py, &base, Some(w), "wake")?);
    }
    Ok(s)
}

/// Runs scenario `s` as `shoal sim run` does and returns its summary.
fn run_summary<'py>(
    py: Python<'py>,
    s: &Scenario,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let out = on_pool(py, threads, progress, |cancel, fraction| {
        shoal_sim2d::run(s, &mut Watch { cancel, fraction })
    })?;
    if out.summary.interrupted {
        return Err(interrupt::cancelled());
    }
    pythonize::pythonize(py, &out.summary).map_err(|e| errors::parameter(e.to_string()))
}

/// The vortex phase-matching sweep (issue 18, `kind = "phase_matching"`):
/// the scenario `toml` (None: scenarios/phase_matching.toml) with its
/// `[phase_matching]` keys replaced by `overrides`, its `duration`, `dt`,
/// `seed` and `[wake]` keys by those given; returns the run's summary (what
/// `shoal sim run --json` prints).
#[pyfunction]
#[pyo3(signature = (toml=None, file="<string>", *, overrides=None, duration=None, dt=None, seed=None, wake=None, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn sim_phase_matching<'py>(
    py: Python<'py>,
    toml: Option<&str>,
    file: &str,
    overrides: Option<Bound<'py, PyDict>>,
    duration: Option<f64>,
    dt: Option<f64>,
    seed: Option<u64>,
    wake: Option<Bound<'py, PyDict>>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut s = experiment_scenario(
        py,
        toml,
        file,
        include_str!("../../scenarios/phase_matching.toml"),
        SimKind::PhaseMatching,
        duration,
        dt,
        seed,
        wake.as_ref(),
    )?;
    let pm = s.phase_matching.clone().unwrap_or_default();
    s.phase_matching = Some(merged(py, &pm, overrides.as_ref(), "phase_matching")?);
    run_summary(py, &s, threads, progress)
}

/// The formation energy comparison (issue 18 part 5, `kind =
/// "formation_energy"`): the scenario `toml` (None:
/// scenarios/formation_energy.toml) with its `[formation_energy]` keys
/// replaced by `overrides` (`controllers` a list of tables), its
/// `duration`, `dt`, `seed` and `[wake]` keys by those given; returns the
/// run's summary (what `shoal sim run --json` prints).
#[pyfunction]
#[pyo3(signature = (toml=None, file="<string>", *, overrides=None, duration=None, dt=None, seed=None, wake=None, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn sim_formation_energy<'py>(
    py: Python<'py>,
    toml: Option<&str>,
    file: &str,
    overrides: Option<Bound<'py, PyDict>>,
    duration: Option<f64>,
    dt: Option<f64>,
    seed: Option<u64>,
    wake: Option<Bound<'py, PyDict>>,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut s = experiment_scenario(
        py,
        toml,
        file,
        include_str!("../../scenarios/formation_energy.toml"),
        SimKind::FormationEnergy,
        duration,
        dt,
        seed,
        wake.as_ref(),
    )?;
    let fe = s.formation_energy.clone().unwrap_or_default();
    s.formation_energy = Some(merged(py, &fe, overrides.as_ref(), "formation_energy")?);
    run_summary(py, &s, threads, progress)
}

/// The shipped scenario of an experiment: "phase_matching",
/// "phase_matching_offset", "formation_energy" or "mixed_shoal"
/// (scenarios/<name>.toml), as TOML.
#[pyfunction]
fn sim_experiment_scenario(name: &str) -> PyResult<&'static str> {
    match name {
        "phase_matching" => Ok(include_str!("../../scenarios/phase_matching.toml")),
        "phase_matching_offset" => Ok(include_str!("../../scenarios/phase_matching_offset.toml")),
        "formation_energy" => Ok(include_str!("../../scenarios/formation_energy.toml")),
        "mixed_shoal" => Ok(include_str!("../../scenarios/mixed_shoal.toml")),
        other => Err(errors::parameter(format!(
            "scenario {other:?}: expected \"phase_matching\", \"phase_matching_offset\", \"formation_energy\" or \"mixed_shoal\""
        ))),
    }
}

/// A sweep's progress: `units` done of `total`, into `fraction`.
fn counter<'a>(
    total: u64,
    fraction: &'a Fraction,
    done: &'a AtomicU64,
) -> impl Fn(u64) + Sync + 'a {
    move |k| {
        let d = done.fetch_add(k, Ordering::Relaxed) + k;
        fraction.set(d as f64 / total.max(1) as f64);
    }
}

/// `shoal sim states`: Couzin et al. 2002's collective states as delta r_o
/// grows (`SweepSettings::couzin2002` with the values given replaced), or
/// with `hysteresis` its two branches. Returns what `--json` prints:
/// {"settings", "points"} or {"settings", "hysteresis"}.
#[pyfunction]
#[pyo3(signature = (*, space="3d", n=None, delta_ro=None, delta_ra=None, settle=None, measure=None, hysteresis=false, runs=None, seed=1, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn agents_states<'py>(
    py: Python<'py>,
    space: &str,
    n: Option<usize>,
    delta_ro: Option<Vec<f64>>,
    delta_ra: Option<f64>,
    settle: Option<u64>,
    measure: Option<u64>,
    hysteresis: bool,
    runs: Option<u64>,
    seed: u64,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let space = match space {
        "3d" => Space::Three,
        "2d" => Space::Two,
        other => {
            return Err(errors::parameter(format!(
                "space {other:?}: expected \"3d\" or \"2d\""
            )));
        }
    };
    let mut s = SweepSettings::couzin2002(space, runs.unwrap_or(1), seed);
    if let Some(v) = n {
        s.n = v;
    }
    if let Some(v) = delta_ro {
        s.delta_ro = v;
    }
    if let Some(v) = delta_ra {
        s.params.delta_ra = v;
    }
    if let Some(v) = settle {
        s.settle_steps = v;
    }
    if let Some(v) = measure {
        s.measure_steps = v;
    }
    s.validate().map_err(to_py)?;
    let total = states::units(&s, hysteresis);
    let done = AtomicU64::new(0);
    let d = PyDict::new(py);
    d.set_item(
        "settings",
        pythonize::pythonize(py, &s).map_err(|e| errors::parameter(e.to_string()))?,
    )?;
    if hysteresis {
        let h = on_pool(py, threads, progress, |cancel, fraction| {
            states::hysteresis_until(&s, &counter(total, fraction, &done), &|| {
                cancel.load(Ordering::Relaxed)
            })
        })?;
        d.set_item(
            "hysteresis",
            pythonize::pythonize(py, &h).map_err(|e| errors::parameter(e.to_string()))?,
        )?;
    } else {
        let pts = on_pool(py, threads, progress, |cancel, fraction| {
            states::sweep_until(&s, &counter(total, fraction, &done), &|| {
                cancel.load(Ordering::Relaxed)
            })
        })?;
        d.set_item(
            "points",
            pythonize::pythonize(py, &pts).map_err(|e| errors::parameter(e.to_string()))?,
        )?;
    }
    Ok(d.into_any())
}

/// `shoal sim informed`: Couzin et al. 2005's effective leadership
/// (`LeadershipSettings::couzin2005` with the values given replaced; 20
/// runs per cell unless given; `steps` also sets the measured window to its
/// last third). Returns what `--json` prints: {"settings", "points"}.
#[pyfunction]
#[pyo3(signature = (*, sizes=None, fractions=None, omega=None, steps=None, runs=None, seed=1, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn agents_informed<'py>(
    py: Python<'py>,
    sizes: Option<Vec<usize>>,
    fractions: Option<Vec<f64>>,
    omega: Option<f64>,
    steps: Option<u64>,
    runs: Option<u64>,
    seed: u64,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut s = LeadershipSettings::couzin2005(runs.unwrap_or(20), seed);
    if let Some(v) = sizes {
        s.sizes = v;
    }
    if let Some(v) = fractions {
        s.fractions = v;
    }
    if let Some(v) = omega {
        s.omega = v;
    }
    if let Some(t) = steps {
        s.steps = t;
        s.window = (t / 3).max(1);
    }
    s.validate().map_err(to_py)?;
    let total = s.units();
    let done = AtomicU64::new(0);
    let pts = on_pool(py, threads, progress, |cancel, fraction| {
        leadership::sweep_until(&s, &counter(total, fraction, &done), &|| {
            cancel.load(Ordering::Relaxed)
        })
    })?;
    let d = PyDict::new(py);
    d.set_item(
        "settings",
        pythonize::pythonize(py, &s).map_err(|e| errors::parameter(e.to_string()))?,
    )?;
    d.set_item(
        "points",
        pythonize::pythonize(py, &pts).map_err(|e| errors::parameter(e.to_string()))?,
    )?;
    Ok(d.into_any())
}

/// `shoal sim leadership`: robots running the go-to controller lead `fish`
/// agents (default 20) across the tank, for each number of `robots`
/// (default 0, 1, 2, 4), `runs` runs each (default 3) of `duration` s
/// (default 30). Returns what `--json` prints: {"fish", "duration_s",
/// "runs", "seed", "points"}.
#[pyfunction]
#[pyo3(signature = (*, fish=None, robots=None, acceptance=None, duration=None, runs=None, seed=1, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn agents_leadership<'py>(
    py: Python<'py>,
    fish: Option<usize>,
    robots: Option<Vec<usize>>,
    acceptance: Option<f64>,
    duration: Option<f64>,
    runs: Option<u64>,
    seed: u64,
    threads: Option<usize>,
    progress: Option<Py<PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let d = ShoalScenario::default();
    let sh = ShoalScenario {
        fish: fish.unwrap_or(20),
        acceptance: acceptance.unwrap_or(d.acceptance),
        ..d
    };
    let duration = duration.unwrap_or(30.0);
    let max = shoal_sim2d::scenario::MAX_DURATION;
    if !(duration.is_finite() && duration > 0.0 && duration <= max) {
        return Err(errors::parameter(format!(
            "duration = {duration}: must be in (0, {max}] s"
        )));
    }
    let base = Scenario::shoal(sh, duration, seed);
    base.validate().map_err(to_py)?;
    let robots = robots.unwrap_or_else(|| vec![0, 1, 2, 4]);
    let runs = runs.unwrap_or(3);
    let total = runs.saturating_mul(robots.len() as u64);
    let done = AtomicU64::new(0);
    let pts = on_pool(py, threads, progress, |cancel, fraction| {
        tank::tank_leadership_until(
            &base,
            &robots,
            runs,
            &counter(total, fraction, &done),
            &|| cancel.load(Ordering::Relaxed),
        )
    })?;
    let out = PyDict::new(py);
    out.set_item("fish", base.shoal.as_ref().map(|s| s.fish))?;
    out.set_item("duration_s", duration)?;
    out.set_item("runs", runs)?;
    out.set_item("seed", seed)?;
    out.set_item(
        "points",
        pythonize::pythonize(py, &pts).map_err(|e| errors::parameter(e.to_string()))?,
    )?;
    Ok(out.into_any())
}

/// Registers the experiments' functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(sim_phase_matching, m)?)?;
    m.add_function(wrap_pyfunction!(sim_formation_energy, m)?)?;
    m.add_function(wrap_pyfunction!(sim_experiment_scenario, m)?)?;
    m.add_function(wrap_pyfunction!(agents_states, m)?)?;
    m.add_function(wrap_pyfunction!(agents_informed, m)?)?;
    m.add_function(wrap_pyfunction!(agents_leadership, m)?)?;
    Ok(())
}
