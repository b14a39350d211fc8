//! Analyses of section 4.2.2: neighbour phase differences, the antiphase
//! error and order parameters, the Lyapunov functions of eq. (4.6) and of
//! the proof of Theorem 4.2.5, synchronization times, the convergence rate,
//! and (with `std`) the Monte Carlo of Theorem 4.2.5.

use alloc::vec;
use alloc::vec::Vec;

use crate::dynamics::Trajectory;
use crate::error::{FormationError, Result};
use crate::graph::Graph;
use crate::math::{antiphase_error, wrap_2pi};

/// One neighbour pair: fish `i` listens to `j` (j in N_i), `diff` =
/// `(theta_i - theta_j) mod 2 pi` in `[0, 2 pi)` (pi at antiphase).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairDifference {
    /// The listening fish (0-based).
    pub i: usize,
    /// Its neighbour (0-based).
    pub j: usize,
    /// `(theta_i - theta_j) mod 2 pi`.
    pub diff: f64,
}

fn check(graph: &Graph, theta: &[f64]) -> Result<()> {
    if theta.len() != graph.len() {
        return Err(FormationError::SizeMismatch {
            expected: graph.len(),
            got: theta.len(),
        });
    }
    match theta.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(FormationError::NonFinitePhase { index }),
        None => Ok(()),
    }
}

/// The phase differences of all neighbour pairs (i ascending, then j).
pub fn pair_differences(graph: &Graph, theta: &[f64]) -> Result<Vec<PairDifference>> {
    check(graph, theta)?;
    let mut v = Vec::with_capacity(graph.edge_count());
    for i in 0..graph.len() {
        for j in graph.neighbours(i) {
            v.push(PairDifference {
                i,
                j,
                diff: wrap_2pi(theta[i] - theta[j]),
            });
        }
    }
    Ok(v)
}

/// `max over neighbour pairs of |(theta_i - theta_j) mod 2 pi - pi|`: zero
/// exactly on E* (eq. 4.8). Zero for a graph without edges.
pub fn max_antiphase_error(graph: &Graph, theta: &[f64]) -> Result<f64> {
    check(graph, theta)?;
    let mut m = 0.0f64;
    for i in 0..graph.len() {
        for j in graph.neighbours(i) {
            m = m.max(antiphase_error(theta[i] - theta[j]));
        }
    }
    Ok(m)
}

/// The antiphase order parameter `r = -(1/|E|) sum_{(i,j)} cos(theta_i -
/// theta_j)` in [-1, 1]: 1 exactly on E*, -1 when all neighbours are in
/// phase. 1 for a graph without edges.
pub fn antiphase_order(graph: &Graph, theta: &[f64]) -> Result<f64> {
    check(graph, theta)?;
    if graph.edge_count() == 0 {
        return Ok(1.0);
    }
    let mut s = 0.0;
    for i in 0..graph.len() {
        for j in graph.neighbours(i) {
            s += libm::cos(theta[i] - theta[j]);
        }
    }
    Ok(-s / graph.edge_count() as f64)
}

/// The staggered Kuramoto order parameter `|(1/n) sum exp(i(theta_k + pi
/// sigma_k))|` for the two-colouring sigma: 1 exactly when the phases are
/// in E* on a weakly connected graph. Errors if E* is empty.
pub fn staggered_order(graph: &Graph, theta: &[f64]) -> Result<f64> {
    check(graph, theta)?;
    let sigma = graph
        .two_colouring()
        .ok_or(FormationError::NoAntiphaseState)?;
    let (mut re, mut im) = (0.0, 0.0);
    for (t, s) in theta.iter().zip(&sigma) {
        let a = t + core::f64::consts::PI * f64::from(*s);
        re += libm::cos(a);
        im += libm::sin(a);
    }
    Ok(libm::hypot(re, im) / theta.len() as f64)
}

/// The Lyapunov functions of section 4.2.2, one per group g (groups are
/// the columns of a formation: `groups[i]` is fish i's column):
///
/// `V_g = sum_{i in g} sum_{j in N_i} w_ij cos^2((theta_i - theta_j) / 2)`,
/// `w_ij = 1` if j is in the same group, 2 otherwise.
///
/// This is `D_max - D` of eq. (4.6) (first column, where it equals
/// `2 l_1 - 2 - D`) and of the proof of Theorem 4.2.5 (later columns,
/// `h_1 + 2 h_2 - D`), since `w (1 - sin^2) = w cos^2`. Along (4.4),
/// `V_g' = -(1/gamma) sum_{i in g} (theta_i' - omega)^2 + sum_{cross (i,j)}
/// sin(theta_i - theta_j) (theta_j' - omega)`: non-increasing for the
/// first column, and for a later column once the columns ahead are at
/// rest (see docs/formation.md).
///
/// Errors: non-finite phases, `groups` or `theta` not of length n, or a
/// group label outside `0..n`.
pub fn lyapunov(graph: &Graph, groups: &[usize], theta: &[f64]) -> Result<Vec<f64>> {
    check(graph, theta)?;
    if groups.len() != graph.len() {
        return Err(FormationError::SizeMismatch {
            expected: graph.len(),
            got: groups.len(),
        });
    }
    // Group labels are 0-based and there are at most n groups.
    if groups.iter().any(|&g| g >= graph.len()) {
        return Err(FormationError::Parameter {
            name: "groups",
            reason: "group labels must be in 0..n",
        });
    }
    let ng = groups.iter().copied().max().map_or(0, |m| m + 1);
    let mut v = vec![0.0; ng];
    for i in 0..graph.len() {
        for j in graph.neighbours(i) {
            let w = if groups[j] == groups[i] { 1.0 } else { 2.0 };
            let c = libm::cos(0.5 * (theta[i] - theta[j]));
            v[groups[i]] += w * c * c;
        }
    }
    Ok(v)
}

/// The maximal antiphase error at every sample of a trajectory.
pub fn error_series(graph: &Graph, traj: &Trajectory) -> Result<Vec<f64>> {
    (0..traj.len())
        .map(|k| max_antiphase_error(graph, traj.sample(k)))
        .collect()
}

/// Time to synchronize within `tol`: the first sample time after which
/// every sample's error stays below `tol`; `None` if the last one does not.
pub fn sync_time(times: &[f64], errors: &[f64], tol: f64) -> Option<f64> {
    let last_bad = errors.iter().rposition(|&e| e.is_nan() || e >= tol);
    match last_bad {
        None => times.first().copied(),
        Some(k) if k + 1 < errors.len() => times.get(k + 1).copied(),
        Some(_) => None,
    }
}

/// The exponential convergence rate of an error series: minus the
/// least-squares slope of `ln(error)` against time over the samples with
/// `lo < error < hi` (the linear regime of Theorem 4.2.4). `None` with
/// fewer than 3 such samples.
pub fn convergence_rate(times: &[f64], errors: &[f64], lo: f64, hi: f64) -> Option<f64> {
    let pts: Vec<(f64, f64)> = times
        .iter()
        .zip(errors)
        .filter(|&(_, &e)| e > lo && e < hi)
        .map(|(&t, &e)| (t, libm::log(e)))
        .collect();
    if pts.len() < 3 {
        return None;
    }
    let m = pts.len() as f64;
    let (st, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mt, my) = (st / m, sy / m);
    let (mut num, mut den) = (0.0, 0.0);
    for (t, y) in &pts {
        num += (t - mt) * (y - my);
        den += (t - mt) * (t - mt);
    }
    if den == 0.0 { None } else { Some(-num / den) }
}

/// Convergence summary of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Max antiphase error over neighbour pairs at the end.
    pub max_antiphase_error: f64,
    /// [`sync_time`] at the tolerance given.
    pub sync_time: Option<f64>,
    /// Antiphase order parameter at the end.
    pub antiphase_order: f64,
    /// Whether G contains a spanning tree.
    pub spanning_tree: bool,
    /// Whether E* is non-empty.
    pub antiphase_set_nonempty: bool,
}

/// Summarizes a trajectory: final error, sync time within `tol`, order.
pub fn summarize(graph: &Graph, traj: &Trajectory, tol: f64) -> Result<Summary> {
    let errs = error_series(graph, traj)?;
    Ok(Summary {
        max_antiphase_error: *errs.last().unwrap_or(&0.0),
        sync_time: sync_time(&traj.times, &errs, tol),
        antiphase_order: antiphase_order(graph, traj.last())?,
        spanning_tree: graph.has_spanning_tree(),
        antiphase_set_nonempty: graph.antiphase_set_nonempty(),
    })
}

/// Options of the Monte Carlo of Theorem 4.2.5.
#[cfg(feature = "std")]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonteCarloOptions {
    /// Number of random initial conditions (>= 1).
    pub runs: usize,
    /// Master seed; run r uses the stream (seed, 0, r).
    pub seed: u64,
    /// Duration of each run (> 0).
    pub t_end: f64,
    /// RK4 step (> 0).
    pub dt: f64,
    /// Antiphase tolerance on the final max error (> 0).
    pub tol: f64,
    /// Runs in parallel over rayon (each run serial): same results.
    pub parallel: bool,
}

/// Result of [`monte_carlo`].
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MonteCarloResult {
    /// Runs whose final max antiphase error is below `tol`.
    pub converged: usize,
    /// `converged / runs`.
    pub fraction: f64,
    /// Final max antiphase error of every run.
    pub final_errors: Vec<f64>,
    /// Sync time of every run (sampled every 10 steps).
    pub sync_times: Vec<Option<f64>>,
}

/// Monte Carlo over initial phases uniform in [0, 2 pi): the fraction of
/// runs that reach antiphase (Theorem 4.2.5: almost all, if G contains a
/// spanning tree). Bit-identical for any thread count.
#[cfg(feature = "std")]
pub fn monte_carlo(
    model: &crate::dynamics::PhaseModel,
    o: &MonteCarloOptions,
) -> Result<MonteCarloResult> {
    let never = core::sync::atomic::AtomicBool::new(false);
    // Never cancelled: always `Some`.
    monte_carlo_cancellable(model, o, &never).map(|r| r.unwrap_or_default())
}

/// [`monte_carlo`] with a cancellation hook: `Ok(None)` soon after
/// `cancel` is set (every run checks it as it integrates). The results
/// are those of [`monte_carlo`].
#[cfg(feature = "std")]
pub fn monte_carlo_cancellable(
    model: &crate::dynamics::PhaseModel,
    o: &MonteCarloOptions,
    cancel: &core::sync::atomic::AtomicBool,
) -> Result<Option<MonteCarloResult>> {
    let Some(runs) = monte_carlo_runs(model, o, 0..o.runs, cancel)? else {
        return Ok(None);
    };
    monte_carlo_reduce(o, &runs).map(Some)
}

/// The outcome of one Monte Carlo run: the final max antiphase error and
/// the sync time (`None`: not synchronized within `tol`).
#[cfg(feature = "std")]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunOutcome {
    /// Final max antiphase error over the neighbour pairs (rad).
    pub final_error: f64,
    /// First sampled time from which the error stays below `tol`.
    pub sync_time: Option<f64>,
}

/// Runs `runs` (a sub-range of `0..o.runs`, e.g. one unit of a distributed
/// sweep) of [`monte_carlo`]: run r starts from the phases of the stream
/// (o.seed, 0, r), so any split into ranges gives the same outcomes as
/// the whole. `Ok(None)` once `cancel` is set. `o.parallel` spreads the
/// runs over rayon (same results).
#[cfg(feature = "std")]
pub fn monte_carlo_runs(
    model: &crate::dynamics::PhaseModel,
    o: &MonteCarloOptions,
    runs: core::ops::Range<usize>,
    cancel: &core::sync::atomic::AtomicBool,
) -> Result<Option<Vec<RunOutcome>>> {
    use crate::dynamics::{Integrator, Parallelism, SimOptions, simulate_cancellable};
    use rayon::prelude::*;
    o.validate()?;
    if runs.start > runs.end || runs.end > o.runs {
        return Err(FormationError::Parameter {
            name: "runs",
            reason: "the range of runs must lie within 0..runs",
        });
    }
    let n = model.len();
    let sim = SimOptions {
        t_end: o.t_end,
        sample_interval: 10.0 * o.dt,
        integrator: Integrator::Rk4 { dt: o.dt },
        parallelism: Parallelism::Serial,
    };
    let one = |r: usize| -> Result<Option<RunOutcome>> {
        let th0 = crate::rng::initial_phases(o.seed, r as u64, n);
        let Some(traj) = simulate_cancellable(model, &th0, &sim, cancel)? else {
            return Ok(None);
        };
        let errs = error_series(model.graph(), &traj)?;
        Ok(Some(RunOutcome {
            final_error: *errs.last().unwrap_or(&0.0),
            sync_time: sync_time(&traj.times, &errs, o.tol),
        }))
    };
    let res: Vec<Result<Option<RunOutcome>>> = if o.parallel {
        runs.into_par_iter().map(one).collect()
    } else {
        runs.map(one).collect()
    };
    res.into_iter().collect()
}

#[cfg(feature = "std")]
impl MonteCarloOptions {
    /// The checks of [`monte_carlo`]: runs in `1..=MAX_RUNS`, positive
    /// `t_end`, `dt` and `tol` (NaN is not positive).
    pub fn validate(&self) -> Result<()> {
        check_monte_carlo(self)
    }
}

#[cfg(feature = "std")]
fn check_monte_carlo(o: &MonteCarloOptions) -> Result<()> {
    use crate::error::positive;
    if o.runs == 0 {
        return Err(FormationError::Parameter {
            name: "runs",
            reason: "must be >= 1",
        });
    }
    if o.runs > crate::limits::MAX_RUNS {
        return Err(FormationError::TooLarge {
            what: "Monte Carlo runs",
            n: o.runs,
            limit: crate::limits::MAX_RUNS,
        });
    }
    positive("t_end", o.t_end)?;
    positive("dt", o.dt)?;
    positive("tol", o.tol)?;
    Ok(())
}

/// Reduces the outcomes of all `o.runs` runs, in run order, to a
/// [`MonteCarloResult`] (the converged runs are those with a final error
/// below `o.tol`).
#[cfg(feature = "std")]
pub fn monte_carlo_reduce(o: &MonteCarloOptions, runs: &[RunOutcome]) -> Result<MonteCarloResult> {
    o.validate()?;
    if runs.len() != o.runs {
        return Err(FormationError::Parameter {
            name: "runs",
            reason: "the outcomes must be those of all runs, in run order",
        });
    }
    let final_errors: Vec<f64> = runs.iter().map(|r| r.final_error).collect();
    let sync_times = runs.iter().map(|r| r.sync_time).collect();
    let converged = final_errors.iter().filter(|&&e| e < o.tol).count();
    Ok(MonteCarloResult {
        converged,
        fraction: converged as f64 / o.runs as f64,
        final_errors,
        sync_times,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sync_time_rules() {
        let t = [0.0, 1.0, 2.0, 3.0];
        assert_eq!(sync_time(&t, &[1.0, 0.5, 0.01, 0.001], 0.1), Some(2.0));
        assert_eq!(sync_time(&t, &[1.0, 0.01, 0.5, 0.001], 0.1), Some(3.0));
        assert_eq!(sync_time(&t, &[1.0, 0.01, 0.001, 0.5], 0.1), None);
        assert_eq!(sync_time(&t, &[0.0; 4], 0.1), Some(0.0));
        assert_eq!(sync_time(&t, &[f64::NAN; 4], 0.1), None);
    }

    #[test]
    fn convergence_rate_of_an_exponential() {
        let t: Vec<f64> = (0..100).map(f64::from).collect();
        let e: Vec<f64> = t.iter().map(|&x| 3.0 * libm::exp(-0.25 * x)).collect();
        let r = convergence_rate(&t, &e, 1e-9, 1e-1).unwrap();
        assert!((r - 0.25).abs() < 1e-12);
        assert_eq!(convergence_rate(&t[..2], &e[..2], 0.0, 10.0), None);
    }

    #[test]
    fn order_parameters_on_e_star() {
        let g = Graph::from_edges(3, &[(0, 1), (1, 0), (1, 2)]).unwrap();
        let th = g.antiphase_point(0.4).unwrap();
        assert!((antiphase_order(&g, &th).unwrap() - 1.0).abs() < 1e-15);
        assert!((staggered_order(&g, &th).unwrap() - 1.0).abs() < 1e-15);
        assert!(max_antiphase_error(&g, &th).unwrap() < 1e-15);
        let th = [0.1, 0.1, 0.1];
        assert!((antiphase_order(&g, &th).unwrap() + 1.0).abs() < 1e-15);
        assert!(max_antiphase_error(&g, &[0.0, f64::NAN, 0.0]).is_err());
        assert!(lyapunov(&g, &[0, 0], &th).is_err());
    }
}
