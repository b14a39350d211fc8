//! Bindings of the chapter-5 engine of shoal-games: snowdrift game, stage
//! matrices of reactive strategies, Nash and correlated equilibria,
//! replicator dynamics with rest-point classification, Table 5.1 and the
//! Fermi sweep of Fig. 5.3 (GIL released, interruptible with Ctrl-C).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use shoal_games::GamesError;
use shoal_games::bimatrix::{Bimatrix, Matrix};
use shoal_games::fermi::{self, FermiParams, FermiPoint, RunLength};
use shoal_games::reactive::{StageGame, parse_strategies};
use shoal_games::replicator::{self, Replicator, RestSet};
use shoal_games::snowdrift::Snowdrift;
use shoal_games::{correlated, nash};

use crate::errors::{self, Kind};

/// Maps a shoal-games error onto the `shoal.errors` hierarchy.
fn err(e: GamesError) -> PyErr {
    match e {
        GamesError::BadStrategy(_) => errors::error(Kind::Parse, e.to_string()),
        GamesError::Cancelled => pyo3::exceptions::PyKeyboardInterrupt::new_err("cancelled"),
        other => errors::parameter(other.to_string()),
    }
}

fn matrix_from(a: &PyReadonlyArray2<'_, f64>) -> PyResult<Matrix> {
    let v = a.as_array();
    let (r, c) = v.dim();
    Matrix::from_row_major(r, c, v.iter().copied().collect()).map_err(err)
}

fn array2<'py>(py: Python<'py>, m: &Matrix) -> PyResult<Bound<'py, PyArray2<f64>>> {
    PyArray1::from_vec(py, m.data().to_vec()).reshape([m.rows(), m.cols()])
}

fn rows2<'py>(py: Python<'py>, rows: &[Vec<f64>]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = rows.first().map_or(0, Vec::len);
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), n])
}

/// A 2-d float array.
type Arr2<'py> = Bound<'py, PyArray2<f64>>;
/// A 1-d float array.
type Arr1<'py> = Bound<'py, PyArray1<f64>>;
/// An extreme equilibrium `(x, y, (u, v))`.
type Extreme = (Vec<f64>, Vec<f64>, (f64, f64));
/// Matrix, closed-form equilibria and welfare of the snowdrift game.
type SnowdriftOut<'py> = (Arr2<'py>, Vec<(f64, f64)>, Vec<f64>);
/// A maximal Nash subset `(xs, ys)`.
type Subset = (Vec<Vec<f64>>, Vec<Vec<f64>>);

fn stage(strategies: &str, b: f64, c: f64, m: u32) -> PyResult<StageGame> {
    let s = parse_strategies(strategies).map_err(err)?;
    StageGame::new(&s, b, c, m).map_err(err)
}

/// The snowdrift game (5.1): `(matrix, [NE1, NE2, NE3], [S_NE12, S_NE3, S_CC])`
/// with the closed forms (5.2)-(5.4) and (5.6).
#[pyfunction]
fn games_snowdrift<'py>(py: Python<'py>, b: f64, c: f64, k: f64) -> PyResult<SnowdriftOut<'py>> {
    let g = Snowdrift::new(b, c, k).map_err(err)?;
    Ok((
        array2(py, &g.matrix())?,
        g.nash_closed_form().to_vec(),
        g.welfare_closed_form().to_vec(),
    ))
}

/// The stage matrix A(k) (eq. 5.7) and the expected mutual-cooperation
/// rounds N_cc of the reactive strategies `strategies` (a spec string).
#[pyfunction]
fn games_stage_matrix<'py>(
    py: Python<'py>,
    strategies: &str,
    b: f64,
    c: f64,
    m: u32,
    k: f64,
) -> PyResult<(Arr2<'py>, Arr2<'py>)> {
    let g = stage(strategies, b, c, m)?;
    let a = g.matrix(k).map_err(err)?;
    Ok((array2(py, &a)?, array2(py, g.ncc())?))
}

/// Nash equilibria of the bimatrix game (a, b) as a list of components,
/// each a dict with `extreme` (list of (x, y, (u, v))) and `subsets` (list
/// of (xs, ys) vertex lists).
#[pyfunction]
fn games_nash<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let game = Bimatrix::new(matrix_from(&a)?, matrix_from(&b)?).map_err(err)?;
    let comps = nash::equilibria(&game).map_err(err)?;
    comps
        .iter()
        .map(|c| {
            let d = PyDict::new(py);
            let ext: Vec<Extreme> = c
                .extreme
                .iter()
                .map(|e| (e.x.clone(), e.y.clone(), e.payoffs))
                .collect();
            d.set_item("extreme", ext)?;
            let subs: Vec<Subset> = c
                .subsets
                .iter()
                .map(|s| (s.xs.clone(), s.ys.clone()))
                .collect();
            d.set_item("subsets", subs)?;
            Ok(d)
        })
        .collect()
}

/// A correlated equilibrium of (a, b) maximising (`objective="max"`) or
/// minimising (`"min"`) social welfare: dict with `p`, `payoffs`, `welfare`.
#[pyfunction]
#[pyo3(signature = (a, b, objective="max"))]
fn games_correlated<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    b: PyReadonlyArray2<'py, f64>,
    objective: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let game = Bimatrix::new(matrix_from(&a)?, matrix_from(&b)?).map_err(err)?;
    let ce = match objective {
        "max" => correlated::max_welfare(&game),
        "min" => correlated::min_welfare(&game),
        other => {
            return Err(errors::parameter(format!(
                "objective must be \"max\" or \"min\", not {other:?}"
            )));
        }
    }
    .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("p", rows2(py, &ce.p)?)?;
    d.set_item("payoffs", ce.payoffs)?;
    d.set_item("welfare", ce.welfare)?;
    Ok(d)
}

/// Whether the joint distribution `p` is a correlated equilibrium of (a, b).
#[pyfunction]
#[pyo3(signature = (a, b, p, tol=1e-9))]
fn games_is_correlated(
    a: PyReadonlyArray2<'_, f64>,
    b: PyReadonlyArray2<'_, f64>,
    p: PyReadonlyArray2<'_, f64>,
    tol: f64,
) -> PyResult<bool> {
    let game = Bimatrix::new(matrix_from(&a)?, matrix_from(&b)?).map_err(err)?;
    let pv = p.as_array();
    let rows: Vec<Vec<f64>> = pv.rows().into_iter().map(|r| r.to_vec()).collect();
    correlated::is_correlated_equilibrium(&game, &rows, tol).map_err(err)
}

fn rest_dict<'py>(py: Python<'py>, r: &RestSet) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("kind", r.kind.as_str())?;
    d.set_item("class", r.class.as_str())?;
    d.set_item("nash", r.nash)?;
    d.set_item("neutrally_stable", r.neutrally_stable)?;
    d.set_item("stable", r.stable)?;
    d.set_item("support", r.support.clone())?;
    d.set_item("vertices", rows2(py, &r.vertices)?)?;
    d.set_item("eigenvalues", r.eigenvalues.clone())?;
    d.set_item("parent", r.parent)?;
    Ok(d)
}

/// Every rest point and continuum of the replicator dynamics (5.8) of the
/// square matrix `a`, classified (list of dicts).
#[pyfunction]
fn games_rest_points<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let m = matrix_from(&a)?;
    let sets = replicator::rest_points(&m).map_err(err)?;
    sets.iter().map(|r| rest_dict(py, r)).collect()
}

/// A trajectory of (5.8): `(t, x)` with `x` of shape (samples, n).
#[pyfunction]
#[pyo3(signature = (a, x0, t_end, dt=0.01, every=1))]
fn games_replicator<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    x0: Vec<f64>,
    t_end: f64,
    dt: f64,
    every: usize,
) -> PyResult<(Arr1<'py>, Arr2<'py>)> {
    let rep = Replicator::new(matrix_from(&a)?).map_err(err)?;
    let tr = py
        .detach(|| rep.integrate(&x0, t_end, dt, every))
        .map_err(err)?;
    Ok((PyArray1::from_vec(py, tr.t), rows2(py, &tr.x)?))
}

/// The flow pattern (Fig. 5.2) on the simplex grid of the given resolution:
/// `(x, dx, speed)` arrays.
#[pyfunction]
fn games_flow_grid<'py>(
    py: Python<'py>,
    a: PyReadonlyArray2<'py, f64>,
    resolution: usize,
) -> PyResult<(Arr2<'py>, Arr2<'py>, Arr1<'py>)> {
    let rep = Replicator::new(matrix_from(&a)?).map_err(err)?;
    let g = rep.flow_grid(resolution).map_err(err)?;
    let xs: Vec<Vec<f64>> = g.iter().map(|p| p.x.clone()).collect();
    let dxs: Vec<Vec<f64>> = g.iter().map(|p| p.dx.clone()).collect();
    let sp: Vec<f64> = g.iter().map(|p| p.speed).collect();
    Ok((
        rows2(py, &xs)?,
        rows2(py, &dxs)?,
        PyArray1::from_vec(py, sp),
    ))
}

/// Table 5.1 by a k sweep: dict with `bifurcations`, `bifurcations_raw`
/// and `rows` (dicts with k_lo, k_hi, at_bifurcation, k, rest_points).
#[pyfunction]
#[pyo3(signature = (strategies, b, c, m, k_min=0.01, k_max=2.5, grid=200))]
#[allow(clippy::too_many_arguments)]
fn games_table<'py>(
    py: Python<'py>,
    strategies: &str,
    b: f64,
    c: f64,
    m: u32,
    k_min: f64,
    k_max: f64,
    grid: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let g = stage(strategies, b, c, m)?;
    let t = py
        .detach(|| replicator::bifurcation_table(&g, k_min, k_max, grid))
        .map_err(err)?;
    let d = PyDict::new(py);
    d.set_item("bifurcations", t.bifurcations.clone())?;
    d.set_item("bifurcations_raw", t.bifurcations_raw.clone())?;
    let rows = PyList::empty(py);
    for r in &t.rows {
        let rd = PyDict::new(py);
        rd.set_item("k_lo", r.k_lo)?;
        rd.set_item("k_hi", r.k_hi)?;
        rd.set_item("at_bifurcation", r.at_bifurcation)?;
        rd.set_item("k", r.k)?;
        let sets = r
            .rest_sets
            .iter()
            .map(|s| rest_dict(py, s))
            .collect::<PyResult<Vec<_>>>()?;
        rd.set_item("rest_points", sets)?;
        rows.append(rd)?;
    }
    d.set_item("rows", rows)?;
    Ok(d)
}

/// The Fermi sweep of Fig. 5.3 (section 5.3): dict of numpy arrays `eta`,
/// `shares` (etas x strategies), `eps_k`, `frac_k_max`, `mean_k`,
/// `mean_games`, `absorbed`, plus `stage_games`. The GIL is released;
/// Ctrl-C cancels (KeyboardInterrupt).
#[pyfunction]
#[pyo3(signature = (strategies, b, c, m, etas, runs, seed, population=12, beta=2.0, k0=0.5, k_min=0.1, k_max=1.5, max_games=10_000_000, fixed_games=None))]
#[allow(clippy::too_many_arguments)]
fn games_fermi_sweep<'py>(
    py: Python<'py>,
    strategies: &str,
    b: f64,
    c: f64,
    m: u32,
    etas: Vec<f64>,
    runs: u64,
    seed: u64,
    population: usize,
    beta: f64,
    k0: f64,
    k_min: f64,
    k_max: f64,
    max_games: u64,
    fixed_games: Option<u64>,
) -> PyResult<Bound<'py, PyDict>> {
    let g = stage(strategies, b, c, m)?;
    if etas.is_empty() {
        return Err(errors::parameter("etas must not be empty"));
    }
    let base = FermiParams {
        population,
        beta,
        eta: etas[0],
        k0,
        k_min,
        k_max,
        run_length: match fixed_games {
            Some(games) => RunLength::Fixed { games },
            None => RunLength::UntilAbsorbed { max_games },
        },
    };
    let cancel = AtomicBool::new(false);
    let mut signal: Option<PyErr> = None;
    let result: Result<Vec<FermiPoint>, GamesError> = py.detach(|| {
        std::thread::scope(|s| {
            let handle =
                s.spawn(|| fermi::fermi_sweep(&g, &base, &etas, runs, seed, None, Some(&cancel)));
            while !handle.is_finished() {
                std::thread::sleep(Duration::from_millis(20));
                if signal.is_none()
                    && let Err(e) = Python::attach(|py| py.check_signals())
                {
                    signal = Some(e);
                    cancel.store(true, Ordering::Relaxed);
                }
            }
            handle.join().unwrap_or(Err(GamesError::Cancelled))
        })
    });
    if let Some(e) = signal {
        return Err(e);
    }
    let pts = result.map_err(err)?;
    let d = PyDict::new(py);
    let col = |f: &dyn Fn(&FermiPoint) -> f64| -> Vec<f64> { pts.iter().map(f).collect() };
    d.set_item("eta", PyArray1::from_vec(py, col(&|p| p.eta)))?;
    let shares: Vec<Vec<f64>> = pts.iter().map(|p| p.shares.clone()).collect();
    d.set_item("shares", rows2(py, &shares)?)?;
    d.set_item("eps_k", PyArray1::from_vec(py, col(&|p| p.eps_k)))?;
    d.set_item("frac_k_max", PyArray1::from_vec(py, col(&|p| p.frac_k_max)))?;
    d.set_item("mean_k", PyArray1::from_vec(py, col(&|p| p.mean_k)))?;
    d.set_item("mean_games", PyArray1::from_vec(py, col(&|p| p.mean_games)))?;
    d.set_item("absorbed", PyArray1::from_vec(py, col(&|p| p.absorbed)))?;
    d.set_item(
        "stage_games",
        pts.iter().map(|p| p.total_games).sum::<u64>(),
    )?;
    Ok(d)
}

/// Registers the chapter-5 names.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    use shoal_games::reactive::{ALLC, STFT, TFT};
    m.add("GAMES_ALLC", (ALLC.u, ALLC.p, ALLC.q))?;
    m.add("GAMES_TFT", (TFT.u, TFT.p, TFT.q))?;
    m.add("GAMES_STFT", (STFT.u, STFT.p, STFT.q))?;
    m.add("GAMES_THESIS_ETAS", fermi::thesis_etas().to_vec())?;
    m.add_function(wrap_pyfunction!(games_snowdrift, m)?)?;
    m.add_function(wrap_pyfunction!(games_stage_matrix, m)?)?;
    m.add_function(wrap_pyfunction!(games_nash, m)?)?;
    m.add_function(wrap_pyfunction!(games_correlated, m)?)?;
    m.add_function(wrap_pyfunction!(games_is_correlated, m)?)?;
    m.add_function(wrap_pyfunction!(games_rest_points, m)?)?;
    m.add_function(wrap_pyfunction!(games_replicator, m)?)?;
    m.add_function(wrap_pyfunction!(games_flow_grid, m)?)?;
    m.add_function(wrap_pyfunction!(games_table, m)?)?;
    m.add_function(wrap_pyfunction!(games_fermi_sweep, m)?)?;
    Ok(())
}
