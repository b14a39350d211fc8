//! Bindings of shoal-formation (thesis ch. 4): formations on the diamond
//! lattice, neighbour graphs, the phase dynamics (4.2)-(4.5), the analyses
//! of section 4.2.2, the radio-channel model and the coupled CPGs of eq. (4.9).
//!
//! Conventions at the edge: fish labels in `neighbors()` and `root_set()`
//! are 1-based (section 4.2.2); array positions (phases, adjacency rows)
//! are 0-based indices.

use std::sync::atomic::AtomicBool;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use shoal_formation::analysis::{self, MonteCarloOptions};
use shoal_formation::channel::{self, Channel, Receiver};
use shoal_formation::cpg::{CoupledCpgParams, simulate_coupled_cpgs};
use shoal_formation::dynamics::{
    Arithmetic, DopriOptions, Integrator, Parallelism, PhaseModel, Precision, SimOptions,
    simulate_cancellable_with,
};
use shoal_formation::formation::{Formation, NeighbourRule, Position};
use shoal_formation::graph::Graph;
use shoal_formation::{FormationError, limits, rng, spectrum};

use crate::{errors, interrupt};

/// Converts a core error into `shoal.errors.ParameterError` (a `ValueError`).
fn err(e: FormationError) -> PyErr {
    errors::parameter(e.to_string())
}

fn rule_from(rule: &str) -> PyResult<NeighbourRule> {
    match rule.to_ascii_lowercase().replace('_', "-").as_str() {
        "front-left" => Ok(NeighbourRule::FrontLeft),
        "front-right" => Ok(NeighbourRule::FrontRight),
        "both-front" | "both" => Ok(NeighbourRule::BothFront),
        _ => Err(errors::parameter(format!(
            "unknown neighbour rule {rule:?} (expected \"front-left\", \"front-right\" or \"both-front\")"
        ))),
    }
}

fn one_based(lists: Vec<Vec<usize>>) -> Vec<Vec<usize>> {
    lists
        .into_iter()
        .map(|l| l.into_iter().map(|j| j + 1).collect())
        .collect()
}

/// A formation on the diamond lattice (sections 4.2.1-4.2.2).
#[pyclass(module = "shoal._shoal", name = "FormationLayout", frozen)]
pub struct FormationLayout {
    inner: Formation,
}

#[pymethods]
impl FormationLayout {
    /// A diamond with the given column lengths, front first (e.g. [2, 3, 4, 3, 2]).
    #[staticmethod]
    fn diamond(lengths: Vec<usize>) -> PyResult<Self> {
        Ok(Self {
            inner: Formation::diamond(&lengths).map_err(err)?,
        })
    }

    /// A formation from explicit (column, lateral half-step) positions.
    #[staticmethod]
    fn from_positions(positions: Vec<(usize, i64)>) -> PyResult<Self> {
        let p: Vec<Position> = positions
            .into_iter()
            .map(|(column, lateral)| Position { column, lateral })
            .collect();
        Ok(Self {
            inner: Formation::from_positions(&p).map_err(err)?,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// (column, lateral) of every fish in label order.
    fn positions(&self) -> Vec<(usize, i64)> {
        self.inner
            .positions()
            .iter()
            .map(|p| (p.column, p.lateral))
            .collect()
    }

    /// The column (0 = front) of every fish in label order.
    fn column_of(&self) -> Vec<usize> {
        self.inner.column_of()
    }

    /// Column lengths, front first.
    fn column_lengths(&self) -> Vec<usize> {
        self.inner.column_lengths()
    }

    /// The neighbour lists N_i, 1-based, one list per fish in label order.
    #[pyo3(signature = (rule="front-left"))]
    fn neighbors(&self, rule: &str) -> PyResult<Vec<Vec<usize>>> {
        Ok(one_based(self.inner.neighbour_lists_with(rule_from(rule)?)))
    }

    /// The neighbour graph G (edge (i, j) iff i in N_j).
    #[pyo3(signature = (rule="front-left"))]
    fn graph(&self, rule: &str) -> PyResult<PhaseGraph> {
        Ok(PhaseGraph {
            inner: self.inner.graph_with(rule_from(rule)?),
        })
    }

    fn __repr__(&self) -> String {
        format!("FormationLayout(columns={:?})", self.inner.column_lengths())
    }
}

/// A directed neighbour graph: row i of the CSR is N_i.
#[pyclass(module = "shoal._shoal", name = "PhaseGraph", frozen)]
#[derive(Clone)]
pub struct PhaseGraph {
    inner: Graph,
}

#[pymethods]
impl PhaseGraph {
    /// From neighbour lists N_i (0-based indices, or 1-based labels).
    #[staticmethod]
    #[pyo3(signature = (lists, one_based=false))]
    fn from_neighbor_lists(lists: Vec<Vec<usize>>, one_based: bool) -> PyResult<Self> {
        let lists: Vec<Vec<usize>> = if one_based {
            lists
                .into_iter()
                .map(|l| {
                    l.into_iter()
                        .map(|j| {
                            j.checked_sub(1)
                                .ok_or_else(|| errors::parameter("labels are 1-based"))
                        })
                        .collect::<PyResult<Vec<usize>>>()
                })
                .collect::<PyResult<_>>()?
        } else {
            lists
        };
        Ok(Self {
            inner: Graph::from_neighbour_lists(&lists).map_err(err)?,
        })
    }

    /// From directed edges (i, j), 0-based: fish j listens to fish i.
    #[staticmethod]
    fn from_edges(n: usize, edges: Vec<(usize, usize)>) -> PyResult<Self> {
        Ok(Self {
            inner: Graph::from_edges(n, &edges).map_err(err)?,
        })
    }

    /// From an n x n 0/1 matrix with a[i, j] = 1 iff j in N_i.
    #[staticmethod]
    fn from_adjacency(a: PyReadonlyArray2<'_, f64>) -> PyResult<Self> {
        let v = a.as_array();
        let (r, c) = v.dim();
        if r != c {
            return Err(errors::parameter(format!(
                "adjacency must be square, got {r} x {c}"
            )));
        }
        let flat: Vec<f64> = v.iter().copied().collect();
        Ok(Self {
            inner: Graph::from_adjacency(r, &flat).map_err(err)?,
        })
    }

    fn __len__(&self) -> usize {
        self.inner.len()
    }

    /// Number of directed edges.
    fn edge_count(&self) -> usize {
        self.inner.edge_count()
    }

    /// The neighbour lists N_i, 1-based.
    fn neighbors(&self) -> Vec<Vec<usize>> {
        one_based(self.inner.neighbour_lists())
    }

    /// Directed edges (i, j), 0-based (i in N_j).
    fn edges(&self) -> Vec<(usize, usize)> {
        self.inner.edges()
    }

    /// Whether some fish reaches all others (Theorems 4.2.4-4.2.5).
    fn has_spanning_tree(&self) -> bool {
        self.inner.has_spanning_tree()
    }

    /// The fish that reach all others, 1-based (empty without a spanning tree).
    fn root_set(&self) -> Vec<usize> {
        self.inner.root_set().into_iter().map(|v| v + 1).collect()
    }

    /// Strongly connected (the thesis's "connected").
    fn is_connected(&self) -> bool {
        self.inner.is_connected()
    }

    /// Connected as an undirected graph.
    fn is_weakly_connected(&self) -> bool {
        self.inner.is_weakly_connected()
    }

    /// The two-colouring sigma (0/1 per fish), or None if E* is empty.
    fn two_colouring(&self) -> Option<Vec<u8>> {
        self.inner.two_colouring()
    }

    /// Whether E* of eq. (4.8) is non-empty.
    fn antiphase_set_nonempty(&self) -> bool {
        self.inner.antiphase_set_nonempty()
    }

    /// A point of E*: base + pi sigma.
    #[pyo3(signature = (base=0.0))]
    fn antiphase_point<'py>(
        &self,
        py: Python<'py>,
        base: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_vec(
            py,
            self.inner.antiphase_point(base).map_err(err)?,
        ))
    }

    /// The dense Laplacian L = D - A (n <= 4096).
    fn laplacian<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let l = spectrum::laplacian_dense(&self.inner).map_err(err)?;
        let n = l.nrows();
        let flat: Vec<f64> = (0..n * n).map(|k| l[(k / n, k % n)]).collect();
        PyArray1::from_vec(py, flat).reshape([n, n])
    }

    /// Eigenvalues of L (complex array, sorted by real part), computed per
    /// strongly connected component.
    fn laplacian_spectrum<'py>(
        &self,
        py: Python<'py>,
    ) -> PyResult<Bound<'py, PyArray1<numpy::Complex64>>> {
        let g = self.inner.clone();
        let s = py
            .detach(move || spectrum::laplacian_spectrum(&g))
            .map_err(err)?;
        Ok(PyArray1::from_vec(
            py,
            s.iter()
                .map(|z| numpy::Complex64::new(z.re, z.im))
                .collect(),
        ))
    }

    fn __repr__(&self) -> String {
        format!(
            "PhaseGraph(n={}, edges={})",
            self.inner.len(),
            self.inner.edge_count()
        )
    }
}

/// (times, phases[k, i]) as numpy arrays.
type Series<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

fn phases(a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    Ok(a.as_slice()
        .map_err(|_| errors::parameter("phases must be a contiguous 1-d array"))?
        .to_vec())
}

// Defaults of the functions below that shoal-formation has no constant or
// `Default` for; the others come from the crate (`SimOptions::default()`,
// `Channel::default()`, `CoupledCpgParams::fig46()`).

/// Natural frequency omega of eq. (4.4), rad/s (as `shoal formation`).
const OMEGA: f64 = 0.0;
/// Coupling gain gamma of eq. (4.4), 1/s (as `shoal formation`).
const GAMMA: f64 = 1.0;
/// Master seed of the random initial phases (as `shoal formation --seed`).
const SEED: u64 = 1;
/// End time of `formation_simulate`, s (as `shoal formation --t-end`).
const SIMULATE_T_END: f64 = 200.0;
/// Monte Carlo (Theorem 4.2.5): duration of a run, s, RK4 step, s, and the
/// tolerance on the final error.
const MONTE_CARLO_T_END: f64 = 150.0;
const MONTE_CARLO_DT: f64 = 0.02;
const MONTE_CARLO_TOL: f64 = 1e-6;
/// Radio channel: RK4 step, s, and the final fraction of the run the
/// steady-state error is taken over.
const CHANNEL_DT: f64 = 0.01;
const CHANNEL_STEADY_FRACTION: f64 = 0.2;
/// Coupled CPGs (Fig. 4.6): end time, s, RK4 step, s, recording interval, s.
const CPG_T_END: f64 = 30.0;
const CPG_DT: f64 = 1e-3;
const CPG_SAMPLE: f64 = 0.01;

/// The RK4 step of `SimOptions::default()`.
fn default_rk4_dt() -> f64 {
    match SimOptions::default().integrator {
        Integrator::Rk4 { dt } => dt,
        Integrator::DormandPrince(o) => o.h_init,
    }
}

/// Simulates eq. (4.4) and returns (times, phases[k, i]). `theta0` None:
/// random phases of `seed` (the stream (seed, 0, 0), as `shoal formation`).
/// Every setting not given keeps its default: t_end 200 s, dt and
/// sample_interval of `SimOptions::default()` (0.01 s, 0.1 s), omega 0,
/// gamma 1, seed 1, RK4 (Dormand-Prince when `adaptive_tol` is given).
/// `arithmetic`: "exact" (default), or the opt-in angle-addition RK4 kernel
/// "f64" / "f32" with `resync_steps` (>= 1, default 64; an error with
/// "exact", as `shoal formation simulate --resync-steps`).
#[pyfunction]
#[pyo3(signature = (graph, theta0=None, *, seed=None, t_end=None, dt=None, omega=None, gamma=None, sample_interval=None, adaptive_tol=None, parallel=false, arithmetic="exact", resync_steps=None))]
#[allow(clippy::too_many_arguments)]
fn formation_simulate<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    theta0: Option<PyReadonlyArray1<'py, f64>>,
    seed: Option<u64>,
    t_end: Option<f64>,
    dt: Option<f64>,
    omega: Option<f64>,
    gamma: Option<f64>,
    sample_interval: Option<f64>,
    adaptive_tol: Option<f64>,
    parallel: bool,
    arithmetic: &str,
    resync_steps: Option<i64>,
) -> PyResult<Series<'py>> {
    let arithmetic = parse_arithmetic(arithmetic, resync_steps)?;
    let th0 = match &theta0 {
        Some(a) => phases(a)?,
        None => {
            let n = graph.inner.len();
            limits::check_vertices(n).map_err(err)?;
            rng::initial_phases(seed.unwrap_or(SEED), 0, n)
        }
    };
    let t_end = t_end.unwrap_or(SIMULATE_T_END);
    let dt = dt.unwrap_or_else(default_rk4_dt);
    let sample_interval = sample_interval.unwrap_or(SimOptions::default().sample_interval);
    let model = PhaseModel::new(
        graph.inner.clone(),
        omega.unwrap_or(OMEGA),
        gamma.unwrap_or(GAMMA),
    )
    .map_err(err)?;
    let integrator = match adaptive_tol {
        Some(tol) => Integrator::DormandPrince(DopriOptions {
            rtol: tol,
            atol: tol,
            h_init: dt,
            ..DopriOptions::default()
        }),
        None => Integrator::Rk4 { dt },
    };
    let o = SimOptions {
        t_end,
        sample_interval,
        integrator,
        parallelism: if parallel {
            Parallelism::Rayon
        } else {
            Parallelism::Serial
        },
    };
    let traj = interrupt::run(py, |cancel| {
        simulate_cancellable_with(&model, &th0, &o, arithmetic, cancel)
    })?
    .map_err(err)?
    .ok_or_else(interrupt::cancelled)?;
    let (rows, n) = (traj.len(), traj.n);
    Ok((
        PyArray1::from_vec(py, traj.times),
        PyArray1::from_vec(py, traj.phases).reshape([rows, n])?,
    ))
}

/// The `Arithmetic` of `formation_simulate` from its `arithmetic` and
/// `resync_steps` arguments, with the rules of `shoal formation simulate
/// --arithmetic / --resync-steps`: `resync_steps` only with "f64" / "f32",
/// in 1..=u32::MAX, default 64.
fn parse_arithmetic(arithmetic: &str, resync_steps: Option<i64>) -> PyResult<Arithmetic> {
    let precision = match arithmetic {
        "exact" => None,
        "f64" => Some(Precision::F64),
        "f32" => Some(Precision::F32),
        other => {
            return Err(errors::parameter(format!(
                "unknown arithmetic {other:?} (expected \"exact\", \"f64\" or \"f32\")"
            )));
        }
    };
    match (precision, resync_steps) {
        (None, Some(_)) => Err(errors::parameter(
            "resync_steps applies to arithmetic \"f64\" or \"f32\" only",
        )),
        (None, None) => Ok(Arithmetic::Exact),
        (Some(precision), r) => {
            let resync_steps = match r {
                None => 64,
                Some(k) => u32::try_from(k).ok().filter(|&k| k >= 1).ok_or_else(|| {
                    errors::parameter(format!("resync_steps must be >= 1 (and < 2^32), got {k}"))
                })?,
            };
            Ok(Arithmetic::AngleAddition {
                resync_steps,
                precision,
            })
        }
    }
}

/// Initial phases uniform in [0, 2 pi) from the stream (seed, 0, run).
#[pyfunction]
#[pyo3(signature = (seed, n, run=0))]
fn formation_random_phases(
    py: Python<'_>,
    seed: u64,
    n: usize,
    run: u64,
) -> PyResult<Bound<'_, PyArray1<f64>>> {
    limits::check_vertices(n).map_err(err)?;
    Ok(PyArray1::from_vec(py, rng::initial_phases(seed, run, n)))
}

/// max over neighbour pairs of |(theta_i - theta_j) mod 2 pi - pi| for each
/// row of `phases` (2-d) or for one phase vector (1-d, as a 1-element array).
#[pyfunction]
fn formation_error_series<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    phases: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let v = phases.as_array();
    let mut out = Vec::with_capacity(v.nrows());
    for row in v.rows() {
        let r: Vec<f64> = row.iter().copied().collect();
        out.push(analysis::max_antiphase_error(&graph.inner, &r).map_err(err)?);
    }
    Ok(PyArray1::from_vec(py, out))
}

/// Neighbour phase differences: (i, j, (theta_i - theta_j) mod 2 pi) per
/// pair, 0-based, j in N_i, for each row of `phases`: returns (i, j, d[k, e]).
#[pyfunction]
#[allow(clippy::type_complexity)]
fn formation_pair_differences<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    phases: PyReadonlyArray2<'py, f64>,
) -> PyResult<(Vec<usize>, Vec<usize>, Bound<'py, PyArray2<f64>>)> {
    let v = phases.as_array();
    let edges = graph.inner.edge_count();
    let mut flat = Vec::with_capacity(v.nrows() * edges);
    let (mut is, mut js) = (Vec::new(), Vec::new());
    for (k, row) in v.rows().into_iter().enumerate() {
        let r: Vec<f64> = row.iter().copied().collect();
        let d = analysis::pair_differences(&graph.inner, &r).map_err(err)?;
        if k == 0 {
            is = d.iter().map(|p| p.i).collect();
            js = d.iter().map(|p| p.j).collect();
        }
        flat.extend(d.iter().map(|p| p.diff));
    }
    let rows = v.nrows();
    Ok((is, js, PyArray1::from_vec(py, flat).reshape([rows, edges])?))
}

/// The Lyapunov functions V_g of section 4.2.2 (eq. 4.6), one per group.
#[pyfunction]
fn formation_lyapunov(
    graph: &PhaseGraph,
    groups: Vec<usize>,
    theta: PyReadonlyArray1<'_, f64>,
) -> PyResult<Vec<f64>> {
    analysis::lyapunov(&graph.inner, &groups, &phases(&theta)?).map_err(err)
}

/// Time after which every error stays below tol (None if the last does not).
#[pyfunction]
fn formation_sync_time(times: Vec<f64>, errors: Vec<f64>, tol: f64) -> Option<f64> {
    analysis::sync_time(&times, &errors, tol)
}

/// Antiphase order parameters: (-mean cos over edges, staggered Kuramoto or None).
#[pyfunction]
fn formation_order(
    graph: &PhaseGraph,
    theta: PyReadonlyArray1<'_, f64>,
) -> PyResult<(f64, Option<f64>)> {
    let th = phases(&theta)?;
    let r = analysis::antiphase_order(&graph.inner, &th).map_err(err)?;
    let s = analysis::staggered_order(&graph.inner, &th).ok();
    Ok((r, s))
}

/// Jacobian of eq. (4.4) at theta (equals -gamma L on E*); omega 0 and
/// gamma 1 unless given.
#[pyfunction]
#[pyo3(signature = (graph, theta, *, omega=None, gamma=None))]
fn formation_jacobian<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    theta: PyReadonlyArray1<'py, f64>,
    omega: Option<f64>,
    gamma: Option<f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let model = PhaseModel::new(
        graph.inner.clone(),
        omega.unwrap_or(OMEGA),
        gamma.unwrap_or(GAMMA),
    )
    .map_err(err)?;
    let j = spectrum::jacobian(&model, &phases(&theta)?).map_err(err)?;
    let n = j.nrows();
    let flat: Vec<f64> = (0..n * n).map(|k| j[(k / n, k % n)]).collect();
    PyArray1::from_vec(py, flat).reshape([n, n])
}

/// Monte Carlo of Theorem 4.2.5: dict with converged, fraction, final_errors,
/// sync_times. Defaults: seed 1, t_end 150 s, dt 0.02 s, tol 1e-6, omega 0,
/// gamma 1.
#[pyfunction]
#[pyo3(signature = (graph, runs, *, seed=None, t_end=None, dt=None, tol=None, omega=None, gamma=None))]
#[allow(clippy::too_many_arguments)]
fn formation_monte_carlo<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    runs: usize,
    seed: Option<u64>,
    t_end: Option<f64>,
    dt: Option<f64>,
    tol: Option<f64>,
    omega: Option<f64>,
    gamma: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let model = PhaseModel::new(
        graph.inner.clone(),
        omega.unwrap_or(OMEGA),
        gamma.unwrap_or(GAMMA),
    )
    .map_err(err)?;
    let o = monte_carlo_options(runs, seed, t_end, dt, tol, true);
    let r = interrupt::run(py, |cancel| {
        analysis::monte_carlo_cancellable(&model, &o, cancel)
    })?
    .map_err(err)?
    .ok_or_else(interrupt::cancelled)?;
    monte_carlo_dict(py, r)
}

/// The Monte Carlo options with the defaults of `formation_monte_carlo`.
fn monte_carlo_options(
    runs: usize,
    seed: Option<u64>,
    t_end: Option<f64>,
    dt: Option<f64>,
    tol: Option<f64>,
    parallel: bool,
) -> MonteCarloOptions {
    MonteCarloOptions {
        runs,
        seed: seed.unwrap_or(SEED),
        t_end: t_end.unwrap_or(MONTE_CARLO_T_END),
        dt: dt.unwrap_or(MONTE_CARLO_DT),
        tol: tol.unwrap_or(MONTE_CARLO_TOL),
        parallel,
    }
}

fn monte_carlo_dict(py: Python<'_>, r: analysis::MonteCarloResult) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("converged", r.converged)?;
    d.set_item("fraction", r.fraction)?;
    d.set_item("final_errors", PyArray1::from_vec(py, r.final_errors))?;
    d.set_item("sync_times", r.sync_times)?;
    Ok(d)
}

/// Checks the graph and the settings of `formation_monte_carlo` (as it
/// does, before any run) without running it.
#[pyfunction]
#[pyo3(signature = (graph, runs, *, seed=None, t_end=None, dt=None, tol=None, omega=None, gamma=None))]
#[allow(clippy::too_many_arguments)]
fn formation_monte_carlo_check(
    graph: &PhaseGraph,
    runs: usize,
    seed: Option<u64>,
    t_end: Option<f64>,
    dt: Option<f64>,
    tol: Option<f64>,
    omega: Option<f64>,
    gamma: Option<f64>,
) -> PyResult<()> {
    PhaseModel::new(
        graph.inner.clone(),
        omega.unwrap_or(OMEGA),
        gamma.unwrap_or(GAMMA),
    )
    .map_err(err)?;
    monte_carlo_options(runs, seed, t_end, dt, tol, false)
        .validate()
        .map_err(err)
}

/// A Monte Carlo unit's `(final_errors, sync_times)`.
type UnitOutcomes<'py> = (Bound<'py, PyArray1<f64>>, Vec<Option<f64>>);

/// One unit of a distributed Monte Carlo: runs `start..end` of
/// `formation_monte_carlo` with the same settings (run r from the stream
/// (seed, 0, r)), serial, GIL released: `(final_errors, sync_times)`.
#[pyfunction]
#[pyo3(signature = (graph, runs, start, end, *, seed=None, t_end=None, dt=None, tol=None, omega=None, gamma=None))]
#[allow(clippy::too_many_arguments)]
fn formation_monte_carlo_unit<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    runs: usize,
    start: usize,
    end: usize,
    seed: Option<u64>,
    t_end: Option<f64>,
    dt: Option<f64>,
    tol: Option<f64>,
    omega: Option<f64>,
    gamma: Option<f64>,
) -> PyResult<UnitOutcomes<'py>> {
    let model = PhaseModel::new(
        graph.inner.clone(),
        omega.unwrap_or(OMEGA),
        gamma.unwrap_or(GAMMA),
    )
    .map_err(err)?;
    let o = monte_carlo_options(runs, seed, t_end, dt, tol, false);
    if start >= end {
        return Err(errors::parameter(format!(
            "runs {start}..{end} must be a non-empty range"
        )));
    }
    let never = AtomicBool::new(false);
    let out = py
        .detach(|| analysis::monte_carlo_runs(&model, &o, start..end, &never))
        .map_err(err)?
        .unwrap_or_default();
    Ok((
        PyArray1::from_vec(py, out.iter().map(|r| r.final_error).collect()),
        out.iter().map(|r| r.sync_time).collect(),
    ))
}

/// Reduces the outcomes of all runs (in run order, as the units returned
/// them) to the dict of `formation_monte_carlo`, with the same tolerance.
#[pyfunction]
#[pyo3(signature = (runs, final_errors, sync_times, *, tol=None))]
fn formation_monte_carlo_reduce<'py>(
    py: Python<'py>,
    runs: usize,
    final_errors: Vec<f64>,
    sync_times: Vec<Option<f64>>,
    tol: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let o = monte_carlo_options(runs, None, None, None, tol, false);
    if final_errors.len() != sync_times.len() {
        return Err(errors::parameter(format!(
            "final_errors has {} entries, sync_times {}",
            final_errors.len(),
            sync_times.len()
        )));
    }
    let outcomes: Vec<analysis::RunOutcome> = final_errors
        .iter()
        .zip(&sync_times)
        .map(|(&final_error, &sync_time)| analysis::RunOutcome {
            final_error,
            sync_time,
        })
        .collect();
    monte_carlo_dict(
        py,
        analysis::monte_carlo_reduce(&o, &outcomes).map_err(err)?,
    )
}

/// Coupling through a radio channel (rate, delay, quantization): dict with
/// times, errors, final_phases, steady_max, steady_mean. Defaults: omega
/// and gamma of Fig. 4.6 (`CoupledCpgParams::fig46()`, 4.69 rad/s, 1.5/s),
/// the channel of `Channel::default()` (0.01 s period, no delay, exact
/// phases, "from-sample"), dt 0.01 s, steady fraction 0.2.
#[pyfunction]
#[pyo3(signature = (graph, theta0, t_end, *, dt=None, omega=None, gamma=None, sample_period=None, delay=None, bits=None, receiver=None, steady_fraction=None))]
#[allow(clippy::too_many_arguments)]
fn formation_channel<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    theta0: PyReadonlyArray1<'py, f64>,
    t_end: f64,
    dt: Option<f64>,
    omega: Option<f64>,
    gamma: Option<f64>,
    sample_period: Option<f64>,
    delay: Option<f64>,
    bits: Option<u32>,
    receiver: Option<&str>,
    steady_fraction: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = Channel::default();
    let receiver = match receiver.map(|r| r.to_ascii_lowercase().replace('_', "-")) {
        None => d.receiver,
        Some(r) => match r.as_str() {
            "hold" => Receiver::Hold,
            "from-sample" => Receiver::FromSample,
            "from-arrival" => Receiver::FromArrival,
            other => {
                return Err(errors::parameter(format!(
                    "unknown receiver {other:?} (expected \"hold\", \"from-sample\" or \"from-arrival\")"
                )));
            }
        },
    };
    let th0 = phases(&theta0)?;
    let fig46 = CoupledCpgParams::fig46();
    let model = PhaseModel::new(
        graph.inner.clone(),
        omega.unwrap_or(fig46.omega),
        gamma.unwrap_or(fig46.gamma),
    )
    .map_err(err)?;
    let ch = Channel {
        sample_period: sample_period.unwrap_or(d.sample_period),
        delay: delay.unwrap_or(d.delay),
        bits: bits.or(d.bits),
        receiver,
    };
    let dt = dt.unwrap_or(CHANNEL_DT);
    let steady_fraction = steady_fraction.unwrap_or(CHANNEL_STEADY_FRACTION);
    let r = py
        .detach(|| channel::simulate_channel(&model, &th0, &ch, t_end, dt, steady_fraction))
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("times", PyArray1::from_vec(py, r.times))?;
    d.set_item("errors", PyArray1::from_vec(py, r.errors))?;
    d.set_item("final_phases", PyArray1::from_vec(py, r.final_phases))?;
    d.set_item("steady_max", r.steady_max)?;
    d.set_item("steady_mean", r.steady_mean)?;
    Ok(d)
}

/// Coupled 3-joint CPGs of eq. (4.9): returns (times, phases[k, i, m],
/// angles[k, i, m]); the CPG settings not given are those of Fig. 4.6
/// (`CoupledCpgParams::fig46()`); t_end 30 s, dt 1 ms, sample 10 ms.
#[pyfunction]
#[pyo3(signature = (graph, first_phases, t_end=None, *, dt=None, sample=None, omega=None, amplitudes=None, biases=None, alpha=None, mu=None, gamma=None, t_on=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn formation_coupled_cpgs<'py>(
    py: Python<'py>,
    graph: &PhaseGraph,
    first_phases: Vec<f64>,
    t_end: Option<f64>,
    dt: Option<f64>,
    sample: Option<f64>,
    omega: Option<f64>,
    amplitudes: Option<(f64, f64, f64)>,
    biases: Option<(f64, f64)>,
    alpha: Option<f64>,
    mu: Option<f64>,
    gamma: Option<f64>,
    t_on: Option<f64>,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, numpy::PyArray3<f64>>,
    Bound<'py, numpy::PyArray3<f64>>,
)> {
    let d = CoupledCpgParams::fig46();
    let p = CoupledCpgParams {
        omega: omega.unwrap_or(d.omega),
        amplitudes: amplitudes.map(|a| [a.0, a.1, a.2]).unwrap_or(d.amplitudes),
        biases: biases.map(|b| [b.0, b.1]).unwrap_or(d.biases),
        alpha: alpha.unwrap_or(d.alpha),
        mu: mu.unwrap_or(d.mu),
        gamma: gamma.unwrap_or(d.gamma),
        t_on: t_on.unwrap_or(d.t_on),
        ..d
    };
    let (t_end, dt, sample) = (
        t_end.unwrap_or(CPG_T_END),
        dt.unwrap_or(CPG_DT),
        sample.unwrap_or(CPG_SAMPLE),
    );
    let r = py
        .detach(|| simulate_coupled_cpgs(&graph.inner, &p, &first_phases, t_end, dt, sample))
        .map_err(err)?;
    let (k, n) = (r.times.len(), r.n);
    Ok((
        PyArray1::from_vec(py, r.times),
        PyArray1::from_vec(py, r.phases).reshape([k, n, 3])?,
        PyArray1::from_vec(py, r.angles).reshape([k, n, 3])?,
    ))
}

/// Registers the formation classes and functions.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<FormationLayout>()?;
    m.add_class::<PhaseGraph>()?;
    m.add_function(wrap_pyfunction!(formation_simulate, m)?)?;
    m.add_function(wrap_pyfunction!(formation_random_phases, m)?)?;
    m.add_function(wrap_pyfunction!(formation_error_series, m)?)?;
    m.add_function(wrap_pyfunction!(formation_pair_differences, m)?)?;
    m.add_function(wrap_pyfunction!(formation_lyapunov, m)?)?;
    m.add_function(wrap_pyfunction!(formation_sync_time, m)?)?;
    m.add_function(wrap_pyfunction!(formation_order, m)?)?;
    m.add_function(wrap_pyfunction!(formation_jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(formation_monte_carlo, m)?)?;
    m.add_function(wrap_pyfunction!(formation_monte_carlo_unit, m)?)?;
    m.add_function(wrap_pyfunction!(formation_monte_carlo_check, m)?)?;
    m.add_function(wrap_pyfunction!(formation_monte_carlo_reduce, m)?)?;
    m.add_function(wrap_pyfunction!(formation_channel, m)?)?;
    m.add_function(wrap_pyfunction!(formation_coupled_cpgs, m)?)?;
    Ok(())
}
