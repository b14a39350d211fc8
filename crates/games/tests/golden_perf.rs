//! Golden outputs pinned bit for bit before the performance work of issue 16
//! (chapter 6 sweep, Fermi process): every optimisation must leave these
//! exactly unchanged (same seeds, same random streams, same results, for
//! any thread count).
//!
//! The expected digests were printed by the code of commit 6c9eba4 (run
//! with `SHOAL_GOLDEN_PRINT=1 cargo test -p shoal-games --test golden_perf
//! -- --nocapture` to print them again). Each digest is FNV-1a over the
//! exact integers and the `to_bits()` of every float of one output.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use shoal_games::fermi::{
    FermiParams, RunLength, equal_counts, fermi_sweep, run_once, run_once_owned,
};
use shoal_games::obstacle::evolution::{
    Evolution, RoleCounts, SummaryObserver, ThresholdSchedule, Trace,
};
use shoal_games::obstacle::montecarlo::{Control, SweepResult, grid, run_sweep, unit_rng};
use shoal_games::reactive::{StageGame, parse_strategies};

/// FNV-1a over 64-bit words.
#[derive(Clone, Copy)]
struct Digest(u64);

impl Digest {
    fn new() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
    fn u(&mut self, x: u64) {
        for b in x.to_le_bytes() {
            self.0 ^= u64::from(b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    fn f(&mut self, x: f64) {
        self.u(x.to_bits());
    }
}

fn check(name: &str, got: u64, expected: u64) {
    if std::env::var_os("SHOAL_GOLDEN_PRINT").is_some() {
        println!("(\"{name}\", 0x{got:016x}),");
        return;
    }
    assert_eq!(
        got, expected,
        "golden `{name}`: got 0x{got:016x}, expected 0x{expected:016x}"
    );
}

fn expected(name: &str) -> u64 {
    GOLDEN
        .iter()
        .find(|(n, _)| *n == name)
        .map_or(0, |&(_, v)| v)
}

fn sweep_digest(r: &SweepResult) -> u64 {
    let mut d = Digest::new();
    d.u(r.total_tasks);
    for p in &r.points {
        d.u(p.point);
        d.u(p.n as u64);
        d.u(p.tasks);
        d.u(p.runs);
        for q in [&p.mean, &p.ci95] {
            for x in [
                q.n_c,
                q.n_b,
                q.n_c_frac,
                q.n_b_frac,
                q.mean_s,
                q.success_rate,
            ] {
                d.f(x);
            }
        }
    }
    d.0
}

fn sweep(
    ns: &[usize],
    lambdas: &[f64],
    fracs: &[f64],
    tasks: u64,
    runs: u64,
    threads: usize,
) -> u64 {
    let points = grid(ns, lambdas, fracs, tasks, 10.0).unwrap();
    let ctl = Control {
        threads: Some(threads),
        ..Default::default()
    };
    sweep_digest(&run_sweep(&points, runs, 2014, ctl).unwrap())
}

/// Obstacle-game sweeps at N = 2, 10, 30 (and odd N), several lambda and
/// T/N, several runs, 1 and 2 threads.
#[test]
fn golden_obstacle_sweeps() {
    for (name, ns) in [
        ("sweep_n2", &[2usize][..]),
        ("sweep_n10", &[10][..]),
        ("sweep_n30", &[30][..]),
        ("sweep_odd", &[3, 7, 13][..]),
    ] {
        let a = sweep(ns, &[0.3, 0.9], &[0.2, 0.4, 0.8], 3000, 4, 1);
        let b = sweep(ns, &[0.3, 0.9], &[0.2, 0.4, 0.8], 3000, 4, 2);
        assert_eq!(a, b, "{name}: 1 vs 2 threads");
        check(name, a, expected(name));
    }
    // A short sweep with beta = 0 and a steep beta, one run (no interval).
    let points: Vec<Evolution> = [0.0, 1e6]
        .iter()
        .map(|&beta| {
            Evolution::new(10, 0.6, 5.0, 500)
                .unwrap()
                .with_beta(beta)
                .unwrap()
        })
        .collect();
    let r = run_sweep(
        &points,
        1,
        7,
        Control {
            threads: Some(1),
            ..Default::default()
        },
    )
    .unwrap();
    check("sweep_beta", sweep_digest(&r), expected("sweep_beta"));
}

fn trace_digest(tr: &Trace) -> u64 {
    let mut d = Digest::new();
    d.u(tr.tasks() as u64);
    for &s in &tr.personalities {
        d.f(s);
    }
    for k in 0..tr.tasks() {
        d.u(u64::from(tr.initiator[k]));
        d.u(u64::from(tr.n_c[k]));
        d.u(u64::from(tr.n_b[k]));
        d.u(u64::from(tr.success[k]));
        d.f(tr.threshold[k]);
    }
    for &r in &tr.roles {
        d.u(u64::from(r));
    }
    d.0
}

/// Full traces (roles path), changed-task schedules, the summary observer
/// and the cold f64 initiator path of extremely shy groups.
#[test]
fn golden_obstacle_traces() {
    for (name, n, lambda, t) in [
        ("trace_n2", 2usize, 0.9, 0.8),
        ("trace_n5", 5, 0.5, 2.0),
        ("trace_n10", 10, 0.9, 4.0),
        ("trace_n30", 30, 0.3, 24.0),
    ] {
        let ev = Evolution::new(n, lambda, t, 1500).unwrap();
        let tr = ev.trace(&mut Xoshiro256PlusPlus::seed_from_u64(n as u64));
        check(name, trace_digest(&tr), expected(name));
    }
    let ev = Evolution::new(10, 0.9, 1.0, 6000)
        .unwrap()
        .with_schedule(ThresholdSchedule::thesis_changed(10))
        .unwrap();
    let tr = ev.trace(&mut Xoshiro256PlusPlus::seed_from_u64(3));
    check(
        "trace_changed",
        trace_digest(&tr),
        expected("trace_changed"),
    );
    let mut obs = (SummaryObserver::new(), RoleCounts::new(10));
    let fish = ev.run(&mut Xoshiro256PlusPlus::seed_from_u64(4), &mut obs);
    let mut d = Digest::new();
    let s = obs.0.summary();
    for x in [s.n_c, s.n_b, s.success_rate, s.mean_s] {
        d.f(x);
    }
    for c in &obs.1.counts {
        for &x in c {
            d.u(x);
        }
    }
    for f in &fish {
        d.f(f.personality());
        d.u(f.weight());
        d.u(f.follow_threshold());
    }
    check("run_changed", d.0, expected("run_changed"));
    // Extremely shy group: total weight below 2^40 at the start.
    let ev = Evolution::new(4, 0.2, 2.0, 800)
        .unwrap()
        .with_initial(vec![1e-9, 3e-9, 2e-8, 5e-10])
        .unwrap();
    let tr = ev.trace(&mut Xoshiro256PlusPlus::seed_from_u64(5));
    check("trace_shy", trace_digest(&tr), expected("trace_shy"));
    let sm = ev.summary(&mut Xoshiro256PlusPlus::seed_from_u64(6));
    let mut d = Digest::new();
    for x in [sm.n_c, sm.n_b, sm.success_rate, sm.mean_s] {
        d.f(x);
    }
    check("summary_shy", d.0, expected("summary_shy"));
}

fn outcome_digest(d: &mut Digest, counts: &[u32], k: f64, games: u64, absorbed: bool) {
    for &c in counts {
        d.u(u64::from(c));
    }
    d.f(k);
    d.u(games);
    d.u(u64::from(absorbed));
}

/// Fermi runs at several eta, b, c (and strategy sets), until absorption
/// and fixed length, and a small sweep with 1 and 2 threads.
#[test]
fn golden_fermi_runs() {
    let thesis = StageGame::thesis();
    let four = StageGame::new(
        &parse_strategies("ALLC,TFT,STFT,ALLD").unwrap(),
        2.0,
        0.5,
        4,
    )
    .unwrap();
    let alt = StageGame::new(&parse_strategies("ALLC,TFT,STFT").unwrap(), 3.0, 1.2, 7).unwrap();
    for (name, game) in [
        ("fermi_thesis", &thesis),
        ("fermi_four", &four),
        ("fermi_alt", &alt),
    ] {
        let mut d = Digest::new();
        for eta in [1.0, 1.6, 2.3, 3.0] {
            for fixed in [None, Some(5000u64)] {
                let mut p = FermiParams::thesis(eta);
                if let Some(games) = fixed {
                    p.run_length = RunLength::Fixed { games };
                }
                let init = equal_counts(p.population, game.strategies().len());
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(eta.to_bits());
                for _ in 0..40 {
                    let o = run_once(game, &p, &init, &mut rng).unwrap();
                    outcome_digest(&mut d, &o.counts, o.k, o.games, o.absorbed);
                }
            }
        }
        check(name, d.0, expected(name));
    }
    // Other population, beta, k bounds.
    let mut d = Digest::new();
    for (pop, beta, k0) in [(2usize, 0.0, 0.5), (7, 0.7, 1.0), (20, 5.0, 0.1)] {
        let p = FermiParams {
            population: pop,
            beta,
            eta: 1.9,
            k0,
            k_min: 0.1,
            k_max: 1.5,
            run_length: RunLength::UntilAbsorbed { max_games: 200_000 },
        };
        let init = equal_counts(pop, 3);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(pop as u64);
        for _ in 0..30 {
            let o = run_once(&thesis, &p, &init, &mut rng).unwrap();
            outcome_digest(&mut d, &o.counts, o.k, o.games, o.absorbed);
        }
    }
    check("fermi_params", d.0, expected("fermi_params"));
    let sweep_d = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let pts = pool
            .install(|| {
                fermi_sweep(
                    &thesis,
                    &FermiParams::thesis(1.0),
                    &[1.0, 1.6, 2.5],
                    300,
                    11,
                    None,
                    None,
                )
            })
            .unwrap();
        let mut d = Digest::new();
        for p in &pts {
            for x in [
                p.eta,
                p.eps_k,
                p.frac_k_max,
                p.mean_k,
                p.mean_games,
                p.absorbed,
            ] {
                d.f(x);
            }
            for &s in &p.shares {
                d.f(s);
            }
            d.u(p.total_games);
        }
        d.0
    };
    let a = sweep_d(1);
    assert_eq!(a, sweep_d(2), "fermi sweep: 1 vs 2 threads");
    check("fermi_sweep", a, expected("fermi_sweep"));
}

/// The engines of the sweep (four runs in lock step, one run by value)
/// agree bit for bit with the generic engine (`Evolution::run` with a
/// `SummaryObserver`, the code the goldens were printed from) on odd and
/// even N, changed-task schedules, extremely shy groups (the cold f64
/// initiator path in some lanes only) and the largest lane group.
#[test]
fn summary_engines_match_the_generic_engine() {
    let reference = |ev: &Evolution, key: u64| {
        let mut obs = SummaryObserver::new();
        ev.run(&mut unit_rng(1, 2, key), &mut obs);
        obs.summary()
    };
    let mut cases = vec![
        Evolution::new(2, 0.9, 0.8, 700).unwrap(),
        Evolution::new(9, 0.4, 3.0, 700).unwrap(),
        Evolution::new(30, 0.9, 12.0, 300).unwrap(),
        Evolution::new(10, 0.9, 1.0, 6000)
            .unwrap()
            .with_schedule(ThresholdSchedule::thesis_changed(10))
            .unwrap(),
        Evolution::new(4, 0.2, 2.0, 800)
            .unwrap()
            .with_initial(vec![1e-9, 3e-9, 2e-8, 5e-10])
            .unwrap(),
        Evolution::new(2047, 0.9, 800.0, 30).unwrap(),
        Evolution::new(2048, 0.9, 800.0, 30).unwrap(),
    ];
    // Shy in some lanes only: lambda close to 1 drives failures to tiny s.
    cases.push(
        Evolution::new(3, 0.99, 3.0, 400)
            .unwrap()
            .with_initial(vec![1e-6, 2e-6, 0.5])
            .unwrap(),
    );
    for ev in &cases {
        let want: Vec<_> = (0..4).map(|k| reference(ev, k)).collect();
        let lanes = ev.summary_lanes(core::array::from_fn(|k| unit_rng(1, 2, k as u64)));
        let pair = ev.summary_pair(unit_rng(1, 2, 0), unit_rng(1, 2, 1));
        for k in 0..4 {
            assert_eq!(lanes[k], want[k], "lanes, N = {}, run {k}", ev.n());
            assert_eq!(
                ev.summary_of(unit_rng(1, 2, k as u64)),
                want[k],
                "by value, N = {}",
                ev.n()
            );
            assert_eq!(
                ev.summary(&mut unit_rng(1, 2, k as u64)),
                want[k],
                "summary, N = {}",
                ev.n()
            );
        }
        assert_eq!(pair[..], want[..2], "pair, N = {}", ev.n());
    }
}

/// `run_once_owned` (the sweep's) and `run_once` give the same outcome.
#[test]
fn fermi_engines_agree() {
    let g = StageGame::thesis();
    for eta in [1.0, 1.6, 2.9] {
        let p = FermiParams::thesis(eta);
        let init = equal_counts(12, 3);
        for seed in 0..50 {
            let a = run_once(&g, &p, &init, &mut Xoshiro256PlusPlus::seed_from_u64(seed)).unwrap();
            let b = run_once_owned(&g, &p, &init, Xoshiro256PlusPlus::seed_from_u64(seed)).unwrap();
            assert_eq!(a, b);
        }
    }
}

/// The digests printed by the code before the optimisation.
const GOLDEN: &[(&str, u64)] = &[
    ("fermi_alt", 0x54f457a670bf5ba9),
    ("fermi_four", 0x40ad7a98fd33dff7),
    ("fermi_params", 0x40cc208adfd3b2b8),
    ("fermi_sweep", 0xa4bd2234d850a603),
    ("fermi_thesis", 0x2ada147927e93757),
    ("run_changed", 0xa5b734fcf5cebbbf),
    ("summary_shy", 0x17a034f117ae18f5),
    ("sweep_beta", 0xe85f5afd9d06ec22),
    ("sweep_n10", 0x4809e5a6837600a5),
    ("sweep_n2", 0x02e6b7802cabc4ed),
    ("sweep_n30", 0x23d35aca49006cba),
    ("sweep_odd", 0x97ce0d39a331310f),
    ("trace_changed", 0x83cf5f50abde19d2),
    ("trace_n10", 0xb771acc6da43c6cc),
    ("trace_n2", 0x11eb3df4a9ba0cd5),
    ("trace_n30", 0x218d92c784a08c27),
    ("trace_n5", 0x5e57a432b3942c87),
    ("trace_shy", 0x0fa503ba893497bf),
];

#[test]
fn run_range_equals_run_unit_for_any_range() {
    use shoal_games::obstacle::evolution::Evolution;
    use shoal_games::obstacle::montecarlo::{run_range, run_unit};
    let ev = Evolution::new(7, 0.6, 2.8, 500).unwrap();
    for (a, b) in [(0u64, 9u64), (3, 4), (5, 14), (2, 2)] {
        let got = run_range(&ev, 11, 3, a..b);
        let want: Vec<_> = (a..b).map(|r| run_unit(&ev, 11, 3, r)).collect();
        assert_eq!(got, want, "runs {a}..{b}");
    }
}
