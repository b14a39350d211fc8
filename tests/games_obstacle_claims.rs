//! The qualitative claims of thesis sections 6.3.3-6.4.3, checked on the
//! model at fixed seeds with statistical tolerances (95 % intervals over
//! independent runs). Where the model does not show a claim, the test pins
//! down what it shows instead (see docs/games-ch6.md, "Findings").

use std::sync::OnceLock;

use shoal_games::obstacle::evolution::{Evolution, ThresholdSchedule, Trace};
use shoal_games::obstacle::montecarlo::{Control, PointResult, grid, run_sweep, unit_rng};

const N: usize = 10;
const TASKS: u64 = 10_000;
const RUNS: u64 = 16;

/// The grid N = 10 x LAMBDAS x FRACS, computed once for all tests.
fn sweep() -> &'static [PointResult] {
    static POINTS: OnceLock<Vec<PointResult>> = OnceLock::new();
    POINTS.get_or_init(|| {
        let pts = grid(&[N], &LAMBDAS, &FRACS, TASKS, 10.0).unwrap();
        run_sweep(&pts, RUNS, 2014, Control::default())
            .unwrap()
            .points
    })
}

fn at(points: &[PointResult], lambda: f64, t: f64) -> &PointResult {
    points
        .iter()
        .find(|p| p.lambda == lambda && (p.threshold - t).abs() < 1e-9)
        .unwrap()
}

const LAMBDAS: [f64; 3] = [0.1, 0.4, 0.9];
const FRACS: [f64; 5] = [0.1, 0.4, 0.7, 0.9, 1.0];

/// Section 6.4.1: "the number of C-players is always around T". The model:
/// |n_C - T| <= 1.4 for every lambda; at lambda = 0.9 n_C sits just above T
/// (n_C ~ floor(T) + 1: one more C-player than needed).
#[test]
fn n_c_is_near_t() {
    let pts = sweep();
    for &l in &LAMBDAS {
        for t in [1.0, 4.0, 7.0, 9.0] {
            let p = at(pts, l, t);
            assert!(
                (p.mean.n_c - t).abs() <= 1.4,
                "lambda {l} T {t}: n_C {}",
                p.mean.n_c
            );
            if l == 0.9 {
                assert!(
                    p.mean.n_c > t && p.mean.n_c <= t + 1.35,
                    "lambda 0.9 T {t}: n_C {}",
                    p.mean.n_c
                );
            }
        }
    }
}

/// Section 6.4.1: "n_B is always around N - T". True for the short-term
/// (lambda = 0.9) evolution, within 0.7; for lambda = 0.1 the model does NOT
/// show it: personalities stay moderate and n_B collapses well below N - T
/// for moderate and hard tasks.
#[test]
fn n_b_is_near_n_minus_t_only_for_large_lambda() {
    let pts = sweep();
    for t in [1.0, 4.0, 7.0, 9.0] {
        let p = at(pts, 0.9, t);
        let target = N as f64 - t;
        assert!(
            (p.mean.n_b - target).abs() <= 0.7,
            "T {t}: n_B {} vs {target}",
            p.mean.n_b
        );
    }
    assert!(at(pts, 0.1, 4.0).mean.n_b < 6.0 - 2.5);
    assert!(at(pts, 0.1, 7.0).mean.n_b < 0.5);
    // lambda = 0.4 lies in between: within 2 of N - T.
    for t in [1.0, 4.0, 7.0, 9.0] {
        assert!((at(pts, 0.4, t).mean.n_b - (N as f64 - t)).abs() <= 2.0);
    }
}

/// Section 6.4.1: "the success rate increases as lambda increases when T is
/// fixed" (intervals must not overlap).
#[test]
fn success_rises_with_lambda() {
    let pts = sweep();
    for t in [4.0, 7.0, 9.0, 10.0] {
        let s: Vec<_> = LAMBDAS.iter().map(|&l| at(pts, l, t)).collect();
        for w in s.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            assert!(
                a.mean.success_rate + a.ci95.success_rate
                    < b.mean.success_rate - b.ci95.success_rate,
                "T {t}: lambda {} {} vs lambda {} {}",
                a.lambda,
                a.mean.success_rate,
                b.lambda,
                b.mean.success_rate
            );
        }
    }
}

/// Section 6.4.1: "the success rate decreases as T increases when lambda is
/// fixed". Strict for lambda = 0.1 and 0.4; at lambda = 0.9 the rate is
/// nearly flat (~0.98) up to T = 0.9N and drops to ~0.5 only at T = N.
#[test]
fn success_falls_with_t() {
    let pts = sweep();
    for l in [0.1, 0.4] {
        let s: Vec<_> = FRACS.iter().map(|&f| at(pts, l, f * N as f64)).collect();
        for w in s.windows(2) {
            assert!(
                w[0].mean.success_rate - w[0].ci95.success_rate
                    > w[1].mean.success_rate + w[1].ci95.success_rate,
                "lambda {l}: T {} {} vs T {} {}",
                w[0].threshold,
                w[0].mean.success_rate,
                w[1].threshold,
                w[1].mean.success_rate
            );
        }
    }
    let s: Vec<f64> = FRACS
        .iter()
        .map(|&f| at(pts, 0.9, f * N as f64).mean.success_rate)
        .collect();
    for w in s.windows(2) {
        assert!(w[1] <= w[0] + 0.005, "lambda 0.9: {s:?}");
    }
    assert!(s[3] > 0.95 && s[4] < 0.55, "lambda 0.9: {s:?}");
}

fn changed_windows(lambda: f64, runs: u64) -> Vec<[f64; 2]> {
    // Mean n_C and n_B over runs in windows of 500 tasks.
    let ev = Evolution::new(N, lambda, 1.0, TASKS)
        .unwrap()
        .with_schedule(ThresholdSchedule::thesis_changed(N))
        .unwrap();
    let mut acc = vec![[0.0; 2]; 20];
    for r in 0..runs {
        let tr: Trace = ev.trace(&mut unit_rng(6, 0, r));
        for (w, a) in acc.iter_mut().enumerate() {
            let s = tr.window_summary(w * 500..(w + 1) * 500);
            a[0] += s.n_c / runs as f64;
            a[1] += s.n_b / runs as f64;
        }
    }
    acc
}

/// Section 6.4.3: after T rises from 0.1N to 0.9N (task 2001) n_C and n_B
/// quickly reach the new T and N - T; after T falls back (task 4001) the
/// group re-adapts quickly for low lambda but slowly for high lambda.
#[test]
fn adaptation_after_a_change_of_t() {
    let w: Vec<Vec<[f64; 2]>> = [0.1, 0.4, 0.9]
        .iter()
        .map(|&l| changed_windows(l, 8))
        .collect();
    for (k, wl) in w.iter().enumerate() {
        // Before the change: easy task, n_C ~ 2.
        assert!(wl[3][0] < 3.0, "lambda #{k}: {:?}", wl[3]);
        // Tasks 3001-4000 (hard): n_C near 9, few bold fish.
        let hard = [(wl[6][0] + wl[7][0]) / 2.0, (wl[6][1] + wl[7][1]) / 2.0];
        assert!(hard[0] > 7.5 && hard[1] < 1.5, "lambda #{k}: hard {hard:?}");
        // The rise is quick: already within the first 500 hard tasks.
        assert!(wl[4][0] > 7.0, "lambda #{k}: {:?}", wl[4]);
    }
    // After the fall: lambda = 0.1 is back within 1000 tasks...
    assert!(w[0][9][0] < 3.0, "lambda 0.1: {:?}", w[0][9]);
    // ... lambda = 0.9 is still far from the easy regime 1000 tasks later
    // and stays above lambda = 0.1 for thousands of tasks.
    assert!(
        w[2][9][0] > w[0][9][0] + 2.0,
        "{:?} vs {:?}",
        w[2][9],
        w[0][9]
    );
    let late = |v: &Vec<[f64; 2]>| v[10..20].iter().map(|x| x[0]).sum::<f64>() / 10.0;
    assert!(
        late(&w[2]) > late(&w[0]) + 1.0,
        "{} vs {}",
        late(&w[2]),
        late(&w[0])
    );
}
