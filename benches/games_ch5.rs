//! Benchmarks of the chapter-5 engine (shoal-games): stage games per second
//! of the Fermi process (one core, both cores), the wall time of the Fig. 5.3
//! sweep, and one complete, classified rest-point enumeration of a 3x3 game
//! (plus the bimatrix Nash enumeration). In the same run, when the Python
//! given by `SHOAL_BENCH_PYTHON` (default `python3`) has them, the same work
//! through nashpy (support enumeration) and egttools
//! (`PairwiseComparisonNumerical`, Fermi process at fixed k) for ratios.
//!
//! `cargo bench --bench games_ch5 -- --warm-up-time 1 --measurement-time 3`.
//! `SHOAL_BENCH_FULL=1` also times the full sweep (41 etas x 10^4 runs);
//! otherwise it is timed at 41 x 500 runs and extrapolated.

use std::hint::black_box;
use std::process::Command;
use std::time::Instant;

use criterion::{Criterion, Throughput, criterion_group};
use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use shoal_games::bimatrix::Bimatrix;
use shoal_games::fermi::{self, FermiParams, RunLength, equal_counts, run_once};
use shoal_games::nash;
use shoal_games::reactive::StageGame;
use shoal_games::replicator::rest_points;

const GAMES_PER_RUN: u64 = 1_000_000;

fn fixed_params() -> FermiParams {
    // eta = 1.6: k keeps moving; strategies still change until absorption,
    // after which every game is still played (fixed length).
    FermiParams {
        run_length: RunLength::Fixed {
            games: GAMES_PER_RUN,
        },
        ..FermiParams::thesis(1.6)
    }
}

fn bench_fermi(c: &mut Criterion) {
    let g = StageGame::thesis();
    let init = equal_counts(12, 3);
    // The realistic regime: runs from equal shares until absorption (the
    // Fig. 5.3 setting) at eta = 1.6; the stage games of a batch of seeds
    // are counted once, then the batch is timed.
    let p = FermiParams::thesis(1.6);
    let batch = |seeds: std::ops::Range<u64>| -> u64 {
        seeds
            .map(|s| {
                let mut rng = Xoshiro256PlusPlus::seed_from_u64(s);
                run_once(&g, &p, &init, &mut rng).unwrap().games
            })
            .sum()
    };
    let games = batch(0..200);
    let mut group = c.benchmark_group("fermi");
    group.sample_size(20);
    group.throughput(Throughput::Elements(games));
    group.bench_function("stage_games_one_core_until_absorbed", |b| {
        b.iter(|| black_box(batch(0..200)))
    });
    // Fixed-length runs (most games after absorption are cheap: P_a and P_b
    // share a strategy).
    let pf = fixed_params();
    group.throughput(Throughput::Elements(GAMES_PER_RUN));
    let mut seed = 0u64;
    group.bench_function("stage_games_one_core_fixed_1e6", |b| {
        b.iter(|| {
            seed += 1;
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
            black_box(run_once(&g, &pf, &init, &mut rng).unwrap())
        })
    });
    // Both cores: 2 x 400 runs until absorption through the rayon sweep.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let pts = fermi::fermi_sweep(&g, &p, &[1.6, 1.6], 400, 7, None, None).unwrap();
    let games2: u64 = pts.iter().map(|x| x.total_games).sum();
    group.throughput(Throughput::Elements(games2));
    group.bench_function("stage_games_two_cores_until_absorbed", |b| {
        b.iter(|| {
            pool.install(|| {
                black_box(fermi::fermi_sweep(&g, &p, &[1.6, 1.6], 400, 7, None, None).unwrap())
            })
        })
    });
    group.finish();
}

fn bench_enumeration(c: &mut Criterion) {
    let g = StageGame::thesis();
    let a = g.matrix(0.45).unwrap();
    let a2 = g.matrix(0.2).unwrap();
    let bm = Bimatrix::symmetric(a.clone()).unwrap();
    let mut group = c.benchmark_group("enumeration_3x3");
    group.bench_function("rest_points_classified_k045", |b| {
        b.iter(|| black_box(rest_points(black_box(&a)).unwrap()))
    });
    group.bench_function("rest_points_classified_k020_continuum", |b| {
        b.iter(|| black_box(rest_points(black_box(&a2)).unwrap()))
    });
    group.bench_function("bimatrix_nash_components_k045", |b| {
        b.iter(|| black_box(nash::equilibria(black_box(&bm)).unwrap()))
    });
    group.finish();
}

fn python() -> String {
    std::env::var("SHOAL_BENCH_PYTHON").unwrap_or_else(|_| "python3".into())
}

fn run_python(code: &str) -> Option<String> {
    let out = Command::new(python()).args(["-c", code]).output().ok()?;
    if !out.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&out.stdout).trim().to_string())
}

fn reference_packages() {
    let a = StageGame::thesis().matrix(0.45).unwrap().to_rows();
    let nashpy = format!(
        r#"
import time, numpy as np, nashpy
A = np.array({a:?})
g = nashpy.Game(A, A.T)
n = 0; t0 = time.perf_counter()
while time.perf_counter() - t0 < 2.0:
    eqs = list(g.support_enumeration()); n += 1
print((time.perf_counter() - t0) / n, len(eqs))
"#
    );
    match run_python(&nashpy) {
        Some(s) => {
            println!("reference nashpy support_enumeration 3x3 (k=0.45): seconds/call, #eq = {s}")
        }
        None => println!("reference nashpy: not available in {}", python()),
    }
    let egt = r#"
import time, numpy as np
from egttools.numerical import PairwiseComparisonNumerical
from egttools.games import Matrix2PlayerGameHolder
k = 0.5
A = np.array([[-5*k+7.5, -5*k+7.5, -4*k+6.5], [-5*k+7.5, -5*k+7.5, 4.5], [-4*k+7.5, 5.5, 0.0]])
game = Matrix2PlayerGameHolder(3, A)
pc = PairwiseComparisonNumerical(12, game, 100000)
steps = 2_000_000
t0 = time.perf_counter()
pc.evolve(steps, 2.0, 1e-3, np.array([4, 4, 4], dtype=np.int64))
dt = time.perf_counter() - t0
print(steps / dt / 1e6)
"#;
    match run_python(egt) {
        Some(s) => println!(
            "reference egttools PairwiseComparisonNumerical (N=12, beta=2, fixed k): {s} M steps/s"
        ),
        None => println!("reference egttools: not available in {}", python()),
    }
}

fn full_sweep() {
    let g = StageGame::thesis();
    let base = FermiParams::thesis(1.0);
    let etas = fermi::thesis_etas();
    let full = std::env::var("SHOAL_BENCH_FULL").is_ok();
    let runs = if full { 10_000 } else { 500 };
    let t0 = Instant::now();
    let pts = fermi::fermi_sweep(&g, &base, &etas, runs, 1, None, None).unwrap();
    let secs = t0.elapsed().as_secs_f64();
    let games: u64 = pts.iter().map(|p| p.total_games).sum();
    println!(
        "Fig. 5.3 sweep, 41 etas x {runs} runs (until absorption), {} threads: {secs:.2} s, {games} stage games, {:.1} M stage games/s{}",
        rayon::current_num_threads(),
        games as f64 / secs / 1e6,
        if full {
            String::new()
        } else {
            format!(
                "; extrapolated to 10^4 runs: {:.1} s",
                secs * 10_000.0 / runs as f64
            )
        }
    );
}

criterion_group!(benches, bench_fermi, bench_enumeration);

fn main() {
    benches();
    full_sweep();
    reference_packages();
    Criterion::default().configure_from_args().final_summary();
}
