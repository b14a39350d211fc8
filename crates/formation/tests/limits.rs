//! Requests too large for memory are errors, not allocation failures (which
//! abort the process): sizes, durations, run counts and labels given by a
//! user are all checked before anything proportional to them is allocated.

use shoal_formation::analysis::{self, MonteCarloOptions};
use shoal_formation::channel::{Channel, simulate_channel};
use shoal_formation::cpg::{CoupledCpgParams, simulate_coupled_cpgs};
use shoal_formation::dynamics::{Integrator, Parallelism, PhaseModel, SimOptions, simulate};
use shoal_formation::formation::{Formation, Position};
use shoal_formation::graph::Graph;
use shoal_formation::limits::{MAX_RECORDED, MAX_RUNS, MAX_VERTICES};
use shoal_formation::{FormationError, rng};

fn too_large<T: std::fmt::Debug>(r: Result<T, FormationError>) -> (&'static str, usize, usize) {
    match r {
        Err(FormationError::TooLarge { what, n, limit }) => (what, n, limit),
        other => panic!("expected TooLarge, got {other:?}"),
    }
}

fn model14() -> PhaseModel {
    let f = Formation::diamond(&[2, 3, 4, 3, 2]).unwrap();
    PhaseModel::new(f.graph(), 4.69, 1.0).unwrap()
}

#[test]
fn formations_and_graphs_beyond_the_vertex_limit_are_errors() {
    let (_, n, limit) = too_large(Formation::diamond(&[MAX_VERTICES + 1]));
    assert_eq!((n, limit), (MAX_VERTICES + 1, MAX_VERTICES));
    // The sum of the column lengths saturates instead of overflowing.
    let (_, n, _) = too_large(Formation::diamond(&[usize::MAX, usize::MAX]));
    assert_eq!(n, usize::MAX);
    too_large(Graph::from_edges(1 << 40, &[]));
    too_large(Graph::from_adjacency(1 << 40, &[]));
    // At the limit itself the check passes (the adjacency size is what fails).
    assert!(matches!(
        Graph::from_adjacency(MAX_VERTICES, &[]),
        Err(FormationError::SizeMismatch { .. })
    ));
}

#[test]
fn a_column_far_behind_the_fish_is_an_empty_column_not_an_allocation() {
    let p = [
        Position {
            column: 0,
            lateral: 0,
        },
        Position {
            column: usize::MAX - 1,
            lateral: 1,
        },
    ];
    assert!(matches!(
        Formation::from_positions(&p),
        Err(FormationError::OffLattice(_))
    ));
}

#[test]
fn recordings_beyond_the_value_limit_are_errors() {
    let m = model14();
    let th0 = rng::initial_phases(1, 0, m.len());
    // RK4: 1e11 steps recorded at every step, 14 values each.
    let opts = SimOptions {
        t_end: 1e9,
        sample_interval: 0.01,
        integrator: Integrator::Rk4 { dt: 0.01 },
        parallelism: Parallelism::Serial,
    };
    let (what, n, limit) = too_large(simulate(&m, &th0, &opts));
    assert!(what.contains("recording interval"), "{what}");
    assert!(n > limit && limit == MAX_RECORDED);
    // Dormand-Prince: samples from t_end / sample_interval.
    let dp = SimOptions {
        integrator: Integrator::DormandPrince(Default::default()),
        ..opts
    };
    too_large(simulate(&m, &th0, &dp));
    // A short run is unaffected.
    let ok = SimOptions { t_end: 1.0, ..opts };
    assert_eq!(simulate(&m, &th0, &ok).unwrap().len(), 101);
}

#[test]
fn channel_buffers_and_coupled_cpg_recordings_are_bounded() {
    let m = model14();
    let th0 = rng::initial_phases(1, 0, m.len());
    // A delay of 1e9 s keeps 1e11 broadcasts of 14 phases in flight.
    let ch = Channel {
        delay: 1e9,
        ..Channel::default()
    };
    too_large(simulate_channel(&m, &th0, &ch, 1.0, 0.01, 0.5));
    let pair = Graph::from_neighbour_lists(&[vec![1], vec![0]]).unwrap();
    let p = CoupledCpgParams::fig46();
    too_large(simulate_coupled_cpgs(
        &pair,
        &p,
        &[2.79, 2.88],
        1e9,
        1e-3,
        1e-3,
    ));
    assert!(matches!(
        simulate_coupled_cpgs(&pair, &p, &[2.79, 2.88], 1e12, 1e-3, 1.0),
        Err(FormationError::Parameter { name: "t_end", .. })
    ));
}

#[test]
fn monte_carlo_runs_and_lyapunov_groups_are_checked() {
    let m = model14();
    let o = MonteCarloOptions {
        runs: MAX_RUNS + 1,
        seed: 1,
        t_end: 1.0,
        dt: 0.01,
        tol: 1e-3,
        parallel: false,
    };
    let (what, _, limit) = too_large(analysis::monte_carlo(&m, &o));
    assert_eq!((what, limit), ("Monte Carlo runs", MAX_RUNS));
    let th = rng::initial_phases(1, 0, m.len());
    let mut groups = vec![0usize; m.len()];
    groups[3] = usize::MAX;
    assert!(matches!(
        analysis::lyapunov(m.graph(), &groups, &th),
        Err(FormationError::Parameter { name: "groups", .. })
    ));
}
