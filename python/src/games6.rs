//! Bindings of the chapter-6 obstacle game (`shoal_games::obstacle`):
//! evolutions with full records, runs and sweeps (GIL released,
//! interruptible with Ctrl-C), and the threshold fit of section 6.3.2.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use shoal_games::GamesError;
use shoal_games::limits;
use shoal_games::obstacle::evolution::{Evolution, RunSummary, ThresholdSchedule, Trace};
use shoal_games::obstacle::experiments::{self, Case, TABLE_6_3, TABLE_6_3_OBSTACLE_3};
use shoal_games::obstacle::fit::TABLE_6_2;
use shoal_games::obstacle::fit::{self, FitResult, SuccessTable};
use shoal_games::obstacle::montecarlo::{
    self, Control, PointResult, Quantities, SweepResult, unit_rng,
};
use shoal_games::obstacle::task;

use crate::errors::{self, Kind};

/// Maps a shoal-games error onto the `shoal.errors` hierarchy.
fn err(e: GamesError) -> PyErr {
    match e {
        GamesError::MalformedSchedule(_) | GamesError::MalformedTable(_) => {
            errors::error(Kind::Parse, e.to_string())
        }
        GamesError::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err("cancelled"),
        other => errors::parameter(other.to_string()),
    }
}

fn evolution(
    n: usize,
    lam: f64,
    schedule: Vec<(u64, f64)>,
    tasks: u64,
    beta: f64,
    initial: Option<Vec<f64>>,
) -> PyResult<Evolution> {
    let schedule = ThresholdSchedule::new(schedule).map_err(err)?;
    let mut ev = Evolution::new(n, lam, schedule.threshold_at(1), tasks)
        .and_then(|e| e.with_schedule(schedule))
        .and_then(|e| e.with_beta(beta))
        .map_err(err)?;
    if let Some(s) = initial {
        ev = ev.with_initial(s).map_err(err)?;
    }
    Ok(ev)
}

/// Runs a sweep with the GIL released; Ctrl-C cancels the remaining units
/// and raises KeyboardInterrupt. Sizes, work and threads are checked
/// (shoal_games::limits) before the worker starts.
fn sweep_interruptible(
    py: Python<'_>,
    points: &[Evolution],
    runs: u64,
    seed: u64,
    threads: Option<usize>,
) -> PyResult<SweepResult> {
    montecarlo::check_sweep(points, runs, threads).map_err(err)?;
    // Waits on a channel (crate::interrupt), so a short sweep returns as
    // soon as it is done; Ctrl-C is polled every 20 ms meanwhile.
    crate::interrupt::run(py, |cancel| {
        montecarlo::run_sweep(
            points,
            runs,
            seed,
            Control {
                progress: None,
                cancel: Some(cancel),
                threads,
            },
        )
    })?
    .map_err(err)
}

/// f(n_C, T) of eq. (6.2).
#[pyfunction]
#[pyo3(signature = (n_c, threshold, beta=task::THESIS_BETA))]
fn obstacle_success_probability(n_c: f64, threshold: f64, beta: f64) -> PyResult<f64> {
    task::check_beta(beta).map_err(err)?;
    if !(n_c.is_finite() && threshold.is_finite()) {
        return Err(errors::parameter("n_c and threshold must be finite"));
    }
    Ok(task::success_probability(n_c, threshold, beta))
}

fn trace_dict<'py>(py: Python<'py>, tr: Trace) -> PyResult<Bound<'py, PyDict>> {
    let n = tr.n;
    let k = tr.tasks();
    let d = PyDict::new(py);
    let pct = tr.role_percentages();
    d.set_item(
        "role_percent",
        PyArray1::from_vec(py, pct.concat()).reshape([n, 3])?,
    )?;
    let counts: Vec<u64> = tr.role_counts.iter().flatten().copied().collect();
    d.set_item(
        "role_counts",
        PyArray1::from_vec(py, counts).reshape([n, 3])?,
    )?;
    d.set_item(
        "personalities",
        PyArray1::from_vec(py, tr.personalities).reshape([k, n])?,
    )?;
    d.set_item("roles", PyArray1::from_vec(py, tr.roles).reshape([k, n])?)?;
    d.set_item("initiator", PyArray1::from_vec(py, tr.initiator))?;
    d.set_item("n_c", PyArray1::from_vec(py, tr.n_c))?;
    d.set_item("n_b", PyArray1::from_vec(py, tr.n_b))?;
    d.set_item("success", PyArray1::from_vec(py, tr.success))?;
    d.set_item("threshold", PyArray1::from_vec(py, tr.threshold))?;
    Ok(d)
}

/// One evolution with full per-task records: run `run` of a one-point
/// sweep with master seed `seed`, or the literal engine if `literal`.
#[pyfunction]
#[pyo3(signature = (n, lam, schedule, tasks, *, seed=0, run=0, beta=task::THESIS_BETA, initial=None, literal=false))]
#[allow(clippy::too_many_arguments)]
fn obstacle_evolve<'py>(
    py: Python<'py>,
    n: usize,
    lam: f64,
    schedule: Vec<(u64, f64)>,
    tasks: u64,
    seed: u64,
    run: u64,
    beta: f64,
    initial: Option<Vec<f64>>,
    literal: bool,
) -> PyResult<Bound<'py, PyDict>> {
    // N and tasks are checked (limits::MAX_FISH, MAX_TASKS) before the
    // initial personalities are allocated, tasks x N (MAX_TRACE_VALUES)
    // before the record is.
    task::check_group_size(n).map_err(err)?;
    limits::check_fish(n).map_err(err)?;
    limits::check("tasks", tasks, limits::MAX_TASKS).map_err(err)?;
    let ev = evolution(n, lam, schedule, tasks, beta, initial)?;
    let mut tr = Trace::try_with_capacity(ev.n(), ev.tasks()).map_err(err)?;
    let tr = py.detach(|| {
        let mut rng = unit_rng(seed, 0, run);
        if literal {
            ev.run_literal(&mut rng, &mut tr);
        } else {
            ev.run(&mut rng, &mut tr);
        }
        tr
    });
    trace_dict(py, tr)
}

fn quantities_dict<'py>(py: Python<'py>, q: &Quantities) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("n_c", q.n_c)?;
    d.set_item("n_b", q.n_b)?;
    d.set_item("n_c_frac", q.n_c_frac)?;
    d.set_item("n_b_frac", q.n_b_frac)?;
    d.set_item("mean_s", q.mean_s)?;
    d.set_item("success_rate", q.success_rate)?;
    Ok(d)
}

fn point_dict<'py>(py: Python<'py>, p: &PointResult) -> PyResult<Bound<'py, PyDict>> {
    let d = quantities_dict(py, &p.mean)?;
    d.set_item("ci95", quantities_dict(py, &p.ci95)?)?;
    d.set_item("n", p.n)?;
    d.set_item("lambda", p.lambda)?;
    d.set_item("threshold", p.threshold)?;
    d.set_item("threshold_frac", p.threshold_frac)?;
    d.set_item("beta", p.beta)?;
    d.set_item("tasks", p.tasks)?;
    d.set_item("runs", p.runs)?;
    Ok(d)
}

/// Means over `runs` independent evolutions of one point, with 95 %
/// confidence half-widths over runs (`threads`: None for all cores).
#[pyfunction]
#[pyo3(signature = (n, lam, schedule, tasks, runs, *, seed=0, beta=task::THESIS_BETA, initial=None, threads=None))]
#[allow(clippy::too_many_arguments)]
fn obstacle_run<'py>(
    py: Python<'py>,
    n: usize,
    lam: f64,
    schedule: Vec<(u64, f64)>,
    tasks: u64,
    runs: u64,
    seed: u64,
    beta: f64,
    initial: Option<Vec<f64>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let ev = evolution(n, lam, schedule, tasks, beta, initial)?;
    let r = sweep_interruptible(py, std::slice::from_ref(&ev), runs, seed, threads)?;
    let d = point_dict(py, &r.points[0])?;
    d.set_item("seed", seed)?;
    d.set_item("wall_seconds", r.wall_seconds)?;
    Ok(d)
}

/// The grid sweep N x lambda x T/N (section 6.4.2): 1-D arrays over the
/// points in grid order (N outermost, then lambda, then T/N).
#[pyfunction]
#[pyo3(signature = (ns, lambdas, threshold_fracs, tasks, runs, *, seed=0, beta=task::THESIS_BETA, threads=None))]
#[allow(clippy::too_many_arguments)]
fn obstacle_sweep<'py>(
    py: Python<'py>,
    ns: Vec<usize>,
    lambdas: Vec<f64>,
    threshold_fracs: Vec<f64>,
    tasks: u64,
    runs: u64,
    seed: u64,
    beta: f64,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyDict>> {
    let points = montecarlo::grid(&ns, &lambdas, &threshold_fracs, tasks, beta).map_err(err)?;
    let r = sweep_interruptible(py, &points, runs, seed, threads)?;
    sweep_dict(py, &r, tasks, beta)
}

/// The dict of `obstacle_sweep` (and of `obstacle_sweep_reduce`).
fn sweep_dict<'py>(
    py: Python<'py>,
    r: &SweepResult,
    tasks: u64,
    beta: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&PointResult) -> f64| -> Vec<f64> { r.points.iter().map(f).collect() };
    d.set_item(
        "n",
        PyArray1::from_vec(py, r.points.iter().map(|p| p.n as u64).collect()),
    )?;
    d.set_item("lambda", PyArray1::from_vec(py, col(&|p| p.lambda)))?;
    d.set_item("threshold", PyArray1::from_vec(py, col(&|p| p.threshold)))?;
    d.set_item(
        "threshold_frac",
        PyArray1::from_vec(py, col(&|p| p.threshold_frac)),
    )?;
    let names: [(&str, Pick); 6] = [
        ("n_c", |q| q.n_c),
        ("n_b", |q| q.n_b),
        ("n_c_frac", |q| q.n_c_frac),
        ("n_b_frac", |q| q.n_b_frac),
        ("mean_s", |q| q.mean_s),
        ("success_rate", |q| q.success_rate),
    ];
    for (name, f) in names {
        d.set_item(name, PyArray1::from_vec(py, col(&|p| f(&p.mean))))?;
        d.set_item(
            format!("{name}_ci95"),
            PyArray1::from_vec(py, col(&|p| f(&p.ci95))),
        )?;
    }
    d.set_item("tasks", tasks)?;
    d.set_item("runs", r.runs)?;
    d.set_item("seed", r.seed)?;
    d.set_item("beta", beta)?;
    d.set_item("total_tasks", r.total_tasks)?;
    d.set_item("wall_seconds", r.wall_seconds)?;
    d.set_item("threads", r.threads)?;
    Ok(d)
}

/// Checks a sweep's grid and sizes as `obstacle_sweep` does (points, runs,
/// total tasks) without running it; returns the number of points.
#[pyfunction]
#[pyo3(signature = (ns, lambdas, threshold_fracs, tasks, runs, *, beta=task::THESIS_BETA))]
fn obstacle_sweep_check(
    ns: Vec<usize>,
    lambdas: Vec<f64>,
    threshold_fracs: Vec<f64>,
    tasks: u64,
    runs: u64,
    beta: f64,
) -> PyResult<usize> {
    let points = montecarlo::grid(&ns, &lambdas, &threshold_fracs, tasks, beta).map_err(err)?;
    montecarlo::check_sweep(&points, runs, None).map_err(err)?;
    Ok(points.len())
}

/// The per-run summaries of one unit of a distributed sweep: runs
/// `start..end` of point `point` of the grid, each from its own stream
/// (seed, point, run) as in `obstacle_sweep`, serial, GIL released. Dict
/// of arrays `tasks`, `n_c`, `n_b`, `success_rate`, `mean_s` (one entry
/// per run, in run order).
#[pyfunction]
#[pyo3(signature = (ns, lambdas, threshold_fracs, tasks, runs, point, start, end, *, seed=0, beta=task::THESIS_BETA))]
#[allow(clippy::too_many_arguments)]
fn obstacle_sweep_unit<'py>(
    py: Python<'py>,
    ns: Vec<usize>,
    lambdas: Vec<f64>,
    threshold_fracs: Vec<f64>,
    tasks: u64,
    runs: u64,
    point: u64,
    start: u64,
    end: u64,
    seed: u64,
    beta: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let points = montecarlo::grid(&ns, &lambdas, &threshold_fracs, tasks, beta).map_err(err)?;
    montecarlo::check_sweep(&points, runs, Some(1)).map_err(err)?;
    let Some(ev) = usize::try_from(point).ok().and_then(|p| points.get(p)) else {
        return Err(errors::parameter(format!(
            "point = {point} is not a point of the grid (it has {})",
            points.len()
        )));
    };
    if start >= end || end > runs {
        return Err(errors::parameter(format!(
            "runs {start}..{end} must be a non-empty range within 0..{runs}"
        )));
    }
    let summaries = py.detach(|| montecarlo::run_range(ev, seed, point, start..end));
    let d = PyDict::new(py);
    d.set_item(
        "tasks",
        PyArray1::from_vec(py, summaries.iter().map(|s| s.tasks).collect()),
    )?;
    let cols: [(&str, SummaryPick); 4] = [
        ("n_c", |s| s.n_c),
        ("n_b", |s| s.n_b),
        ("success_rate", |s| s.success_rate),
        ("mean_s", |s| s.mean_s),
    ];
    for (name, f) in cols {
        d.set_item(
            name,
            PyArray1::from_vec(py, summaries.iter().map(f).collect()),
        )?;
    }
    Ok(d)
}

/// Reduces the per-run summaries of a whole sweep (every point's runs
/// `0..runs`, points in grid order, as `obstacle_sweep_unit` returns them)
/// to the dict of `obstacle_sweep`: the same reduction in the same order,
/// so the same bits. `wall_seconds` and `threads` are those given.
#[pyfunction]
#[pyo3(signature = (ns, lambdas, threshold_fracs, tasks, runs, summaries, *, seed=0, beta=task::THESIS_BETA, wall_seconds=0.0, threads=0))]
#[allow(clippy::too_many_arguments)]
fn obstacle_sweep_reduce<'py>(
    py: Python<'py>,
    ns: Vec<usize>,
    lambdas: Vec<f64>,
    threshold_fracs: Vec<f64>,
    tasks: u64,
    runs: u64,
    summaries: Bound<'py, PyDict>,
    seed: u64,
    beta: f64,
    wall_seconds: f64,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let points = montecarlo::grid(&ns, &lambdas, &threshold_fracs, tasks, beta).map_err(err)?;
    montecarlo::check_sweep(&points, runs, None).map_err(err)?;
    let total = points.len() * runs as usize;
    let column = |name: &str| -> PyResult<Vec<f64>> {
        let v: Vec<f64> = summaries
            .get_item(name)?
            .ok_or_else(|| errors::parameter(format!("summaries has no column {name:?}")))?
            .extract()?;
        if v.len() != total {
            return Err(errors::parameter(format!(
                "summaries[{name:?}] has {} entries, not points x runs = {total}",
                v.len()
            )));
        }
        Ok(v)
    };
    let (n_c, n_b, rate, mean_s) = (
        column("n_c")?,
        column("n_b")?,
        column("success_rate")?,
        column("mean_s")?,
    );
    let runs_us = runs as usize;
    let points_out = points
        .iter()
        .enumerate()
        .map(|(p, ev)| {
            let rs: Vec<RunSummary> = (p * runs_us..(p + 1) * runs_us)
                .map(|i| RunSummary {
                    tasks: ev.tasks(),
                    n_c: n_c[i],
                    n_b: n_b[i],
                    success_rate: rate[i],
                    mean_s: mean_s[i],
                })
                .collect();
            montecarlo::reduce_point(p as u64, ev, &rs)
        })
        .collect();
    let r = SweepResult {
        seed,
        runs,
        total_tasks: points.iter().map(|e| e.tasks()).sum::<u64>() * runs,
        wall_seconds,
        threads,
        points: points_out,
    };
    sweep_dict(py, &r, tasks, beta)
}

fn fit_dict<'py>(py: Python<'py>, f: &FitResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("label", &f.label)?;
    d.set_item("beta", f.beta)?;
    d.set_item("T", f.t)?;
    d.set_item("sse", f.sse)?;
    d.set_item("r2", f.r2)?;
    d.set_item("rmse", f.rmse)?;
    Ok(d)
}

/// Picks one quantity out of a [`RunSummary`].
type SummaryPick = fn(&RunSummary) -> f64;

/// Picks one quantity out of a [`Quantities`].
type Pick = fn(&Quantities) -> f64;

type TableRow = (String, Vec<f64>, Vec<f64>);

fn rows(tables: Vec<SuccessTable>) -> Vec<TableRow> {
    tables
        .into_iter()
        .map(|t| (t.label, t.n_c, t.rate))
        .collect()
}

fn tables_from(rows: Vec<TableRow>) -> PyResult<Vec<SuccessTable>> {
    rows.into_iter()
        .map(|(l, n, r)| SuccessTable::new(l, n, r).map_err(err))
        .collect()
}

/// Least-squares fit of T in eq. (6.2) at fixed beta (section 6.3.2).
#[pyfunction]
#[pyo3(signature = (n_c, rates, beta=task::THESIS_BETA, label=String::new()))]
fn obstacle_fit<'py>(
    py: Python<'py>,
    n_c: Vec<f64>,
    rates: Vec<f64>,
    beta: f64,
    label: String,
) -> PyResult<Bound<'py, PyDict>> {
    let t = SuccessTable::new(label, n_c, rates).map_err(err)?;
    fit_dict(py, &fit::fit_threshold(&t, beta).map_err(err)?)
}

/// Table 6.1 as `(label, n_c, rates)` rows.
#[pyfunction]
fn obstacle_table_6_1() -> Vec<TableRow> {
    rows(fit::table_6_1())
}

/// Parses a success-rate table laid out as Table 6.1 into rows.
#[pyfunction]
fn obstacle_parse_table(text: &str) -> PyResult<Vec<TableRow>> {
    Ok(rows(fit::parse_table(text).map_err(err)?))
}

/// The smallest beta in [lo, hi] from which the worst RMSE of the fits is
/// below `rmse_max` (None if never in the range).
#[pyfunction]
#[pyo3(signature = (tables, rmse_max=1e-3, lo=1.0, hi=50.0))]
fn obstacle_min_acceptable_beta(
    tables: Vec<TableRow>,
    rmse_max: f64,
    lo: f64,
    hi: f64,
) -> PyResult<Option<f64>> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite() && rmse_max > 0.0) {
        return Err(errors::parameter(
            "need 0 < lo <= hi < inf and rmse_max > 0",
        ));
    }
    fit::min_acceptable_beta(&tables_from(tables)?, rmse_max, lo, hi).map_err(err)
}

/// The threshold schedule of section 6.4.3 (errata 3) for N fish:
/// `[(1, 0.1 N), (2001, 0.9 N), (4001, 0.1 N)]`.
#[pyfunction]
#[pyo3(signature = (n=10))]
fn obstacle_changed_schedule(n: usize) -> Vec<(u64, f64)> {
    ThresholdSchedule::thesis_changed(n).segments().to_vec()
}

fn case_dict<'py>(py: Python<'py>, c: &Case, fixed: bool) -> PyResult<Bound<'py, PyDict>> {
    let ev = &c.evolution;
    let d = PyDict::new(py);
    d.set_item("figure", c.figure)?;
    d.set_item("n", ev.n())?;
    d.set_item("lam", ev.lambda())?;
    if fixed {
        d.set_item("threshold", ev.schedule().threshold_at(1))?;
    } else {
        d.set_item("segments", ev.schedule().segments().to_vec())?;
    }
    d.set_item("tasks", ev.tasks())?;
    Ok(d)
}

/// The settings of Figs. 6.13-6.18 (section 6.4.1), in figure order.
#[pyfunction]
fn obstacle_fixed_tasks(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    experiments::fixed_tasks()
        .map_err(err)?
        .iter()
        .map(|c| case_dict(py, c, true))
        .collect()
}

/// The settings of Figs. 6.35-6.37 (section 6.4.3), in figure order.
#[pyfunction]
fn obstacle_changed_tasks(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    experiments::changed_tasks()
        .map_err(err)?
        .iter()
        .map(|c| case_dict(py, c, false))
        .collect()
}

/// Registers the chapter-6 names.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("OBSTACLE_BETA", task::THESIS_BETA)?;
    m.add("OBSTACLE_MAX_FISH", shoal_games::limits::MAX_FISH)?;
    m.add("OBSTACLE_SWEEP_N", experiments::SWEEP_N.to_vec())?;
    m.add("OBSTACLE_SWEEP_LAMBDAS", experiments::sweep_lambdas())?;
    m.add(
        "OBSTACLE_SWEEP_THRESHOLD_FRACS",
        experiments::sweep_threshold_fracs(),
    )?;
    m.add("OBSTACLE_SWEEP_RUNS", experiments::SWEEP_RUNS)?;
    m.add("OBSTACLE_SIM_TASKS", experiments::SIM_TASKS)?;
    m.add("OBSTACLE_EXPERIMENT_TASKS", experiments::EXPERIMENT_TASKS)?;
    m.add("OBSTACLE_TABLE_6_2", TABLE_6_2.to_vec())?;
    let table_6_3: Vec<_> = TABLE_6_3
        .iter()
        .chain(std::iter::once(&TABLE_6_3_OBSTACLE_3))
        .copied()
        .collect();
    m.add("OBSTACLE_TABLE_6_3", table_6_3)?;
    m.add_function(wrap_pyfunction!(obstacle_changed_schedule, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_fixed_tasks, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_changed_tasks, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_success_probability, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_evolve, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_run, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_sweep, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_sweep_unit, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_sweep_check, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_sweep_reduce, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_fit, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_table_6_1, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_parse_table, m)?)?;
    m.add_function(wrap_pyfunction!(obstacle_min_acceptable_beta, m)?)?;
    Ok(())
}
