//! Chapter 4 of the thesis, checked end to end on the core crate.

use shoal_formation::analysis::{self, MonteCarloOptions};
use shoal_formation::dynamics::{
    DopriOptions, Integrator, Parallelism, PhaseModel, Rk4, SimOptions, simulate,
};
use shoal_formation::formation::{Formation, NeighbourRule, Position};
use shoal_formation::graph::Graph;
use shoal_formation::{FormationError, rng, spectrum};

fn fig43() -> Formation {
    Formation::diamond(&[2, 3, 4, 3, 2]).unwrap()
}

/// 1-based neighbour lists.
fn one_based(f: &Formation, rule: NeighbourRule) -> Vec<Vec<usize>> {
    f.neighbour_lists_with(rule)
        .iter()
        .map(|l| l.iter().map(|j| j + 1).collect())
        .collect()
}

#[test]
fn fig43_labels_and_neighbour_lists() {
    let f = fig43();
    assert_eq!(f.len(), 14, "Fig. 4.3: fourteen fish");
    assert_eq!(f.column_lengths(), vec![2, 3, 4, 3, 2]);
    // Section 4.2.2: front to back, left to right.
    let p = f.positions();
    for w in p.windows(2) {
        assert!(
            w[0].column < w[1].column
                || (w[0].column == w[1].column && w[0].lateral < w[1].lateral)
        );
    }
    let expected: Vec<Vec<usize>> = vec![
        vec![2],
        vec![1],
        vec![4],
        vec![1, 3, 5],
        vec![2, 4],
        vec![7],
        vec![3, 6, 8],
        vec![4, 7, 9],
        vec![5, 8],
        vec![6, 11],
        vec![7, 10, 12],
        vec![8, 11],
        vec![10, 14],
        vec![11, 13],
    ];
    assert_eq!(one_based(&f, NeighbourRule::FrontLeft), expected);
}

#[test]
fn neighbour_rule_facts_of_section_421() {
    let f = fig43();
    let g = f.graph();
    let col = f.column_of();
    for i in 0..g.len() {
        // "a fish may have at most three neighbors"
        assert!(g.neighbours(i).len() <= 3);
        for j in g.neighbours(i) {
            let back = g.neighbours(j).any(|x| x == i);
            if col[i] == col[j] {
                // fact 1: same column => symmetric
                assert!(back);
                assert_eq!((p(&f, i) - p(&f, j)).abs(), 2);
            } else {
                // fact 2: different columns => asymmetric, and only from the column ahead
                assert!(!back);
                assert_eq!(col[j] + 1, col[i]);
                assert_eq!(p(&f, j), p(&f, i) - 1, "front-left, not front-right");
            }
        }
    }
    // "no edge ... ends at a vertex in G_1": the first column listens only to itself.
    for i in 0..2 {
        assert!(g.neighbours(i).all(|j| col[j] == 0));
    }
    assert_eq!(g.edge_count(), 2 * (1 + 2 + 3 + 2 + 1) + (2 + 3 + 3 + 2));
}

fn p(f: &Formation, i: usize) -> i64 {
    f.positions()[i].lateral
}

#[test]
fn spanning_tree_root_set_and_antiphase_set() {
    let g = fig43().graph();
    assert!(g.has_spanning_tree());
    assert_eq!(
        g.root_set(),
        vec![0, 1],
        "the first column reaches everyone"
    );
    assert!(
        !g.is_connected(),
        "not strongly connected: information flows backwards only"
    );
    assert!(g.is_weakly_connected());
    assert!(g.antiphase_set_nonempty());
    // The colouring is ((lateral + column) / 2) mod 2 up to a global flip.
    let f = fig43();
    let sigma = g.two_colouring().unwrap();
    for (i, q) in f.positions().iter().enumerate() {
        let c = ((q.lateral + q.column as i64).div_euclid(2)).rem_euclid(2) as u8;
        assert_eq!(
            sigma[i] ^ sigma[0],
            c ^ ((f.positions()[0].lateral.div_euclid(2)).rem_euclid(2) as u8)
        );
    }
    // Why front-left matters (section 4.2.1): with both front fish as
    // neighbours, E* is empty; front-right alone is the mirror image.
    assert!(
        !fig43()
            .graph_with(NeighbourRule::BothFront)
            .antiphase_set_nonempty()
    );
    assert!(
        fig43()
            .graph_with(NeighbourRule::FrontRight)
            .antiphase_set_nonempty()
    );
}

#[test]
fn invalid_layouts_are_errors() {
    assert!(matches!(
        Formation::diamond(&[]),
        Err(FormationError::Empty)
    ));
    assert!(matches!(
        Formation::diamond(&[2, 4]),
        Err(FormationError::OffLattice(_))
    ));
    assert!(matches!(
        Formation::diamond(&[3, 3]),
        Err(FormationError::OffLattice(_))
    ));
    assert!(matches!(
        Formation::diamond(&[2, 0, 2]),
        Err(FormationError::OffLattice(_))
    ));
    let a = Position {
        column: 0,
        lateral: 0,
    };
    let b = Position {
        column: 1,
        lateral: 1,
    };
    assert!(matches!(
        Formation::from_positions(&[a, a]),
        Err(FormationError::DuplicatePosition { .. })
    ));
    assert!(matches!(
        Formation::from_positions(&[
            a,
            Position {
                column: 1,
                lateral: 0
            }
        ]),
        Err(FormationError::OffLattice(_))
    ));
    assert!(matches!(
        Formation::from_positions(&[
            a,
            Position {
                column: 2,
                lateral: 0
            }
        ]),
        Err(FormationError::OffLattice(_))
    ));
    assert!(matches!(
        Formation::from_positions(&[]),
        Err(FormationError::Empty)
    ));
    // Explicit positions: a staggered pair of columns of 3 (not centrable).
    let f = Formation::from_positions(&[
        b,
        a,
        Position {
            column: 0,
            lateral: 2,
        },
        Position {
            column: 0,
            lateral: 4,
        },
        Position {
            column: 1,
            lateral: 3,
        },
        Position {
            column: 1,
            lateral: 5,
        },
    ])
    .unwrap();
    assert_eq!(f.column_lengths(), vec![3, 3]);
    assert_eq!(f.neighbour_lists()[3], vec![0, 4]);
    assert!(f.graph().has_spanning_tree());
}

fn simulate_fig44(seed: u64, t_end: f64) -> (Vec<f64>, Vec<f64>, PhaseModel) {
    let f = fig43();
    let model = PhaseModel::new(f.graph(), 0.0, 1.0).unwrap();
    let th0 = rng::initial_phases(seed, 0, 14);
    let o = SimOptions {
        t_end,
        sample_interval: 0.1,
        integrator: Integrator::Rk4 { dt: 0.01 },
        parallelism: Parallelism::Serial,
    };
    let traj = simulate(&model, &th0, &o).unwrap();
    let errs = analysis::error_series(model.graph(), &traj).unwrap();
    (traj.times.clone(), errs, model)
}

#[test]
fn fig44_fourteen_fish_reach_antiphase() {
    for seed in 1..=5 {
        let (t, e, _) = simulate_fig44(seed, 200.0);
        let last = *e.last().unwrap();
        assert!(last < 1e-9, "seed {seed}: final error {last}");
        let ts = analysis::sync_time(&t, &e, 1e-3).unwrap();
        assert!(ts > 0.0 && ts < 120.0, "seed {seed}: sync time {ts}");
    }
}

#[test]
fn lyapunov_first_column_non_increasing_and_later_columns_once_front_rests() {
    let f = fig43();
    let g = f.graph();
    let cols = f.column_of();
    let model = PhaseModel::new(g.clone(), 0.0, 1.0).unwrap();
    let o = SimOptions {
        t_end: 30.0,
        sample_interval: 0.01,
        integrator: Integrator::Rk4 { dt: 0.01 },
        parallelism: Parallelism::Serial,
    };
    for seed in 0..10 {
        let th0 = rng::initial_phases(100 + seed, 0, 14);
        let traj = simulate(&model, &th0, &o).unwrap();
        let v: Vec<Vec<f64>> = (0..traj.len())
            .map(|k| analysis::lyapunov(&g, &cols, traj.sample(k)).unwrap())
            .collect();
        for w in v.windows(2) {
            assert!(w[1][0] <= w[0][0] + 1e-12, "column 1 V increased");
        }
        // V_1 -> 0 (eq. 4.6: minimum zero at antiphase).
        assert!(v.last().unwrap()[0] < 1e-6);
    }
    // Later columns: put the columns ahead at rest in antiphase, then V_p is
    // non-increasing for p = 2..5 (the induction step of Theorem 4.2.5).
    let star = g.antiphase_point(0.3).unwrap();
    let o = SimOptions {
        t_end: 100.0,
        sample_interval: 0.05,
        ..o
    };
    for seed in 0..6 {
        let mut th0 = rng::initial_phases(200 + seed, 0, 14);
        th0[..2].copy_from_slice(&star[..2]);
        let mut prefix = 2;
        for (p, len) in f.column_lengths().iter().enumerate().skip(1) {
            let traj = simulate(&model, &th0, &o).unwrap();
            let v: Vec<f64> = (0..traj.len())
                .map(|k| analysis::lyapunov(&g, &cols, traj.sample(k)).unwrap()[p])
                .collect();
            for w in v.windows(2) {
                assert!(w[1] <= w[0] + 1e-12, "column {} V increased", p + 1);
            }
            // Next round: the columns up to p have come to rest in antiphase.
            th0 = traj.last().to_vec();
            prefix += len;
            assert!(
                analysis::max_antiphase_error(
                    &g.induced(&(0..prefix).collect::<Vec<_>>()).unwrap(),
                    &th0[..prefix]
                )
                .unwrap()
                    < 1e-6
            );
        }
    }
}

#[test]
fn lyapunov_of_a_later_column_can_increase_while_the_front_moves() {
    // The thesis writes V_2' = -sum theta_i'^2 for column 2; the exact
    // derivative has the extra term sum_cross sin(theta_i - theta_j) theta_j',
    // which can be positive while column 1 is still moving.
    let f = fig43();
    let g = f.graph();
    let cols = f.column_of();
    let model = PhaseModel::new(g.clone(), 0.0, 1.0).unwrap();
    let o = SimOptions {
        t_end: 5.0,
        sample_interval: 0.01,
        integrator: Integrator::Rk4 { dt: 0.01 },
        parallelism: Parallelism::Serial,
    };
    let mut found = false;
    for seed in 0..50 {
        let traj = simulate(&model, &rng::initial_phases(seed, 0, 14), &o).unwrap();
        let v: Vec<f64> = (0..traj.len())
            .map(|k| analysis::lyapunov(&g, &cols, traj.sample(k)).unwrap()[1])
            .collect();
        if v.windows(2).any(|w| w[1] > w[0] + 1e-6) {
            found = true;
            break;
        }
    }
    assert!(
        found,
        "expected a transient increase of V_2 for some initial condition"
    );
}

#[test]
fn laplacian_spectrum_of_fig43_and_linearization() {
    let g = fig43().graph();
    let spec = spectrum::laplacian_spectrum(&g).unwrap();
    assert_eq!(spec.len(), 14);
    // Block method == dense Schur on the full matrix.
    let dense = spectrum::laplacian_dense(&g).unwrap();
    let mut d: Vec<f64> = dense.complex_eigenvalues().iter().map(|z| z.re).collect();
    d.sort_by(f64::total_cmp);
    for (a, b) in spec.iter().zip(&d) {
        // Eigenvalue 1 is shared by columns 4 and 5 (non-normal coupling):
        // the dense Schur form is accurate there only to ~sqrt(eps).
        assert!((a.re - b).abs() < 1e-6 && a.im == 0.0, "{a:?} vs {b}");
    }
    // A simple zero eigenvalue, the rest positive (spanning tree, [59]).
    assert!(spec[0].re.abs() < 1e-12);
    assert!(spec[1].re > 0.1);
    // Column blocks: P2 -> {0, 2}; last column P2 + I -> {1, 3}; column 4: P3 + I -> {1, 2, 4}.
    for x in [2.0, 3.0, 4.0] {
        assert!(spec.iter().any(|z| (z.re - x).abs() < 1e-12), "missing {x}");
    }
    // Jacobian at a point of E* = -gamma L.
    let model = PhaseModel::new(g.clone(), 0.5, 1.7).unwrap();
    let star = g.antiphase_point(1.1).unwrap();
    let jm = spectrum::jacobian(&model, &star).unwrap();
    let diff = (&jm + &dense * 1.7).abs().max();
    assert!(diff < 1e-12, "{diff}");
    // Jacobian == finite differences of the vector field at a random point.
    let th = rng::initial_phases(3, 0, 14);
    let j = spectrum::jacobian(&model, &th).unwrap();
    let (mut fp, mut fm) = (vec![0.0; 14], vec![0.0; 14]);
    for c in 0..14 {
        let (mut a, mut b) = (th.clone(), th.clone());
        a[c] += 1e-6;
        b[c] -= 1e-6;
        model.derivative(&a, &mut fp).unwrap();
        model.derivative(&b, &mut fm).unwrap();
        for r in 0..14 {
            assert!(((fp[r] - fm[r]) / 2e-6 - j[(r, c)]).abs() < 1e-7);
        }
    }
}

#[test]
fn simulated_convergence_rate_matches_the_slowest_eigenvalue() {
    let g = fig43().graph();
    let spec = spectrum::laplacian_spectrum(&g).unwrap();
    for gamma in [1.0, 0.5] {
        let rate = spectrum::slowest_rate(&spec, gamma).unwrap();
        let model = PhaseModel::new(g.clone(), 0.0, gamma).unwrap();
        let o = SimOptions {
            t_end: 60.0 / gamma,
            sample_interval: 0.1,
            integrator: Integrator::Rk4 { dt: 0.01 },
            parallelism: Parallelism::Serial,
        };
        for seed in [1, 2, 3] {
            let traj = simulate(&model, &rng::initial_phases(seed, 0, 14), &o).unwrap();
            let e = analysis::error_series(&g, &traj).unwrap();
            let measured = analysis::convergence_rate(&traj.times, &e, 1e-11, 1e-4).unwrap();
            assert!(
                (measured / rate - 1.0).abs() < 0.05,
                "gamma {gamma} seed {seed}: {measured} vs {rate}"
            );
        }
    }
}

#[test]
fn monte_carlo_almost_all_initial_phases_reach_antiphase() {
    let model = PhaseModel::new(fig43().graph(), 0.0, 1.0).unwrap();
    let mut o = MonteCarloOptions {
        runs: 24,
        seed: 42,
        t_end: 150.0,
        dt: 0.02,
        tol: 1e-6,
        parallel: false,
    };
    let serial = analysis::monte_carlo(&model, &o).unwrap();
    o.parallel = true;
    let par = analysis::monte_carlo(&model, &o).unwrap();
    assert_eq!(serial, par, "bit-identical for any thread count");
    assert_eq!(serial.fraction, 1.0, "{:?}", serial.final_errors);
    // Without a spanning tree nothing forces two separate pieces into antiphase.
    let two = Graph::from_neighbour_lists(&[vec![1], vec![0], vec![3], vec![2], vec![]]).unwrap();
    let m2 = PhaseModel::new(two, 0.0, 1.0).unwrap();
    let r = analysis::monte_carlo(
        &m2,
        &MonteCarloOptions {
            runs: 4,
            t_end: 20.0,
            ..o
        },
    )
    .unwrap();
    assert_eq!(r.fraction, 1.0, "pairs still antiphase internally");
    // An odd cycle: E* empty, never reached.
    let tri = Graph::from_edges(3, &[(0, 1), (1, 0), (1, 2), (2, 1), (2, 0), (0, 2)]).unwrap();
    let m3 = PhaseModel::new(tri, 0.0, 1.0).unwrap();
    let r = analysis::monte_carlo(
        &m3,
        &MonteCarloOptions {
            runs: 4,
            t_end: 20.0,
            ..o
        },
    )
    .unwrap();
    assert_eq!(r.fraction, 0.0);
    assert!(analysis::monte_carlo(&model, &MonteCarloOptions { runs: 0, ..o }).is_err());
}

fn big_diamond(cols: usize, width: usize) -> Formation {
    let lengths: Vec<usize> = (0..cols).map(|c| width + (c % 2)).collect();
    Formation::diamond(&lengths).unwrap()
}

#[test]
fn parallel_rk4_and_dopri_are_bit_identical_to_serial() {
    let f = big_diamond(132, 500); // n = 66066 >= PARALLEL_MIN
    assert!(f.len() >= shoal_formation::dynamics::PARALLEL_MIN);
    let model = PhaseModel::new(f.graph(), 4.69, 1.0).unwrap();
    let th0 = rng::initial_phases(5, 0, f.len());
    let mut a = th0.clone();
    let mut b = th0.clone();
    let mut rs = Rk4::new(f.len(), Parallelism::Serial);
    let mut rp = Rk4::new(f.len(), Parallelism::Rayon);
    for _ in 0..20 {
        rs.step(&model, &mut a, 0.01).unwrap();
        rp.step(&model, &mut b, 0.01).unwrap();
    }
    assert!(a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits()));
    assert_ne!(a, th0);
    let o = |par| SimOptions {
        t_end: 0.5,
        sample_interval: 0.25,
        integrator: Integrator::DormandPrince(DopriOptions::default()),
        parallelism: par,
    };
    let s = simulate(&model, &th0, &o(Parallelism::Serial)).unwrap();
    let p = simulate(&model, &th0, &o(Parallelism::Rayon)).unwrap();
    assert_eq!(s, p);
}

#[test]
fn parallel_results_do_not_depend_on_the_thread_count() {
    // The rayon paths split work into fixed chunks, so 1, 3 or 4 worker
    // threads give the serial bits; the Monte Carlo collects runs in order.
    let f = big_diamond(132, 500);
    let model = PhaseModel::new(f.graph(), 4.69, 1.0).unwrap();
    let th0 = rng::initial_phases(6, 0, f.len());
    let rk4 = |par| {
        let mut th = th0.clone();
        let mut rk = Rk4::new(f.len(), par);
        for _ in 0..5 {
            rk.step(&model, &mut th, 0.01).unwrap();
        }
        th
    };
    let dopri = |par| {
        let o = SimOptions {
            t_end: 0.2,
            sample_interval: 0.1,
            integrator: Integrator::DormandPrince(DopriOptions::default()),
            parallelism: par,
        };
        simulate(&model, &th0, &o).unwrap()
    };
    let small = PhaseModel::new(fig43().graph(), 0.0, 1.0).unwrap();
    let mc = |parallel| {
        let o = MonteCarloOptions {
            runs: 12,
            seed: 3,
            t_end: 30.0,
            dt: 0.01,
            tol: 1e-3,
            parallel,
        };
        analysis::monte_carlo(&small, &o).unwrap()
    };
    let (rk_serial, dp_serial, mc_serial) = (
        rk4(Parallelism::Serial),
        dopri(Parallelism::Serial),
        mc(false),
    );
    for threads in [1, 3, 4] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let (rk, dp, m) =
            pool.install(|| (rk4(Parallelism::Rayon), dopri(Parallelism::Rayon), mc(true)));
        assert!(
            rk.iter()
                .zip(&rk_serial)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "RK4, {threads} threads"
        );
        assert_eq!(dp, dp_serial, "Dormand-Prince, {threads} threads");
        assert_eq!(m, mc_serial, "Monte Carlo, {threads} threads");
    }
}

#[test]
fn rk4_agrees_with_dopri_on_fig44() {
    let f = fig43();
    let model = PhaseModel::new(f.graph(), 4.69, 1.0).unwrap();
    let th0 = rng::initial_phases(8, 0, 14);
    let rk = simulate(
        &model,
        &th0,
        &SimOptions {
            t_end: 20.0,
            sample_interval: 1.0,
            integrator: Integrator::Rk4 { dt: 0.005 },
            parallelism: Parallelism::Serial,
        },
    )
    .unwrap();
    let dp = simulate(
        &model,
        &th0,
        &SimOptions {
            t_end: 20.0,
            sample_interval: 1.0,
            integrator: Integrator::DormandPrince(DopriOptions {
                rtol: 1e-11,
                atol: 1e-11,
                ..DopriOptions::default()
            }),
            parallelism: Parallelism::Serial,
        },
    )
    .unwrap();
    assert_eq!(rk.times.len(), dp.times.len());
    let d = rk
        .phases
        .iter()
        .zip(&dp.phases)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-8, "{d}");
    // Eq. (4.4) vs (4.5): omega only adds omega t to every phase.
    let m0 = PhaseModel::new(f.graph(), 0.0, 1.0).unwrap();
    let r0 = simulate(
        &m0,
        &th0,
        &SimOptions {
            t_end: 20.0,
            sample_interval: 1.0,
            integrator: Integrator::Rk4 { dt: 0.005 },
            parallelism: Parallelism::Serial,
        },
    )
    .unwrap();
    for k in 0..rk.len() {
        for i in 0..14 {
            let shifted = r0.sample(k)[i] + 4.69 * rk.times[k];
            assert!((rk.sample(k)[i] - shifted).abs() < 1e-9);
        }
    }
}

#[test]
fn onboard_law_matches_the_simulator_bitwise() {
    let f = fig43();
    let model = PhaseModel::new(f.graph(), 4.69, 1.5).unwrap();
    let th = rng::initial_phases(11, 0, 14);
    let mut k = vec![0.0; 14];
    model.derivative(&th, &mut k).unwrap();
    for i in 0..14 {
        let nb: Vec<f64> = model.graph().neighbours(i).map(|j| th[j]).collect();
        let v = model.law().phase_velocity(th[i], &nb).unwrap();
        assert_eq!(v.to_bits(), k[i].to_bits());
    }
}

#[test]
fn errors_on_bad_input() {
    let g = fig43().graph();
    assert!(PhaseModel::new(g.clone(), 0.0, 0.0).is_err());
    assert!(PhaseModel::new(g.clone(), f64::INFINITY, 1.0).is_err());
    let m = PhaseModel::new(g.clone(), 0.0, 1.0).unwrap();
    let mut th = vec![0.0; 14];
    th[5] = f64::NAN;
    assert!(matches!(
        simulate(&m, &th, &SimOptions::default()),
        Err(FormationError::NonFinitePhase { index: 5 })
    ));
    assert!(matches!(
        simulate(&m, &[0.0; 3], &SimOptions::default()),
        Err(FormationError::SizeMismatch { .. })
    ));
    let mut rk = Rk4::new(3, Parallelism::Serial);
    assert!(rk.step(&m, &mut [0.0; 14], 0.1).is_err());
    assert!(analysis::max_antiphase_error(&g, &[0.0; 2]).is_err());
    assert!(spectrum::jacobian(&m, &th).is_err());
}

mod fig46 {
    use shoal_formation::cpg::{CoupledCpgParams, simulate_coupled_cpgs};
    use shoal_formation::graph::Graph;
    use shoal_formation::math::{antiphase_error, wrap_2pi};

    fn pair() -> Graph {
        Graph::from_neighbour_lists(&[vec![1], vec![0]]).unwrap()
    }

    #[test]
    fn fig46_two_fish_first_joints_reach_antiphase() {
        let p = CoupledCpgParams::fig46();
        let run = simulate_coupled_cpgs(&pair(), &p, &[2.79, 2.88], 30.0, 1e-3, 0.01).unwrap();
        let k_on = run.times.iter().position(|&t| t >= 2.0).unwrap();
        // Before t = 2 s the fish swim uncoupled: the difference stays at -0.09.
        let d_on = wrap_2pi(run.phase(k_on, 0, 0) - run.phase(k_on, 1, 0));
        assert!(
            (d_on - (core::f64::consts::TAU - 0.09)).abs() < 1e-9,
            "{d_on}"
        );
        let last = run.times.len() - 1;
        let e = antiphase_error(run.phase(last, 0, 0) - run.phase(last, 1, 0));
        assert!(e < 1e-6, "final first-joint error {e}");
        // The joints of each fish keep their biases.
        for i in 0..2 {
            let b2 = wrap_2pi(run.phase(last, i, 1) - run.phase(last, i, 0));
            assert!((b2 - wrap_2pi(-1.33)).abs() < 1e-6, "{b2}");
        }
        // Convergence rate. Only joint 1 is corrected, so the common phase
        // velocity moves by delta/3 and joint 1 leads its bias by
        // c delta, c = (2 (N-1) / (N mu)) (1 - 1/N) = 0.2039 s (docs/cpg.md):
        // the linear rate is (2 gamma / 3) / (1 + 2 gamma c) = 0.6205/s,
        // against 2 gamma = 3/s for the bare phase model (4.4).
        let err_at = |t: f64| {
            let k = run.times.iter().position(|&x| x >= t).unwrap();
            antiphase_error(run.phase(k, 0, 0) - run.phase(k, 1, 0))
        };
        let rate = (err_at(14.0) / err_at(24.0)).ln() / 10.0;
        let c = (2.0 * 2.0 / (3.0 * p.mu)) * (2.0 / 3.0);
        let predicted = (2.0 * p.gamma / 3.0) / (1.0 + 2.0 * p.gamma * c);
        assert!(
            (rate / predicted - 1.0).abs() < 0.06,
            "rate {rate} vs {predicted}"
        );
    }

    #[test]
    fn fig46_sign_of_the_coupling() {
        // The opposite sign (omega - gamma sum sin) synchronizes in phase.
        let p = CoupledCpgParams {
            sign: -1.0,
            ..CoupledCpgParams::fig46()
        };
        let run = simulate_coupled_cpgs(&pair(), &p, &[2.79, 2.88], 30.0, 1e-3, 0.1).unwrap();
        let last = run.times.len() - 1;
        let d = wrap_2pi(run.phase(last, 0, 0) - run.phase(last, 1, 0));
        assert!(d.min(core::f64::consts::TAU - d) < 1e-6, "{d}");
        let bad = CoupledCpgParams {
            gamma: 0.0,
            ..CoupledCpgParams::fig46()
        };
        assert!(simulate_coupled_cpgs(&pair(), &bad, &[2.79, 2.88], 1.0, 1e-3, 0.1).is_err());
        assert!(
            simulate_coupled_cpgs(&pair(), &CoupledCpgParams::fig46(), &[2.79], 1.0, 1e-3, 0.1)
                .is_err()
        );
        assert!(
            simulate_coupled_cpgs(
                &pair(),
                &CoupledCpgParams::fig46(),
                &[2.79, f64::NAN],
                1.0,
                1e-3,
                0.1
            )
            .is_err()
        );
    }
}
