//! Benchmark of the chapter-6 Monte Carlo engine (thesis section 6.4.2).
//!
//! 1. criterion: one evolution of 10^4 tasks (N = 10, lambda = 0.9, T = 4),
//!    reported as tasks per second on one core;
//! 2. tasks per second per core on a one-thread slice of the statistical
//!    sweep (every point of the grid, `SHOAL_BENCH_SLICE_RUNS` runs each,
//!    default 2);
//! 3. the wall time of the full sweep (1080 points x 100 runs x 10^4 tasks =
//!    1.08e9 tasks) on all cores (skip with `SHOAL_BENCH_QUICK=1`, or shrink
//!    with `SHOAL_BENCH_SWEEP_RUNS`);
//! 4. the NumPy implementation vectorised over runs
//!    (`benches/games_obstacle_numpy.py`) on a slice (N = 10, lambda = 0.9,
//!    T = 0.4N, 100 runs x 2000 tasks) and the ratio of the per-core rates.
//!    The interpreter is `$SHOAL_PYTHON`, else `.venv/bin/python`, else
//!    `python3`, whichever imports numpy.
//!
//! Run: `cargo bench --bench games_obstacle -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;
use std::path::Path;
use std::process::Command;
use std::time::Instant;

use criterion::{Criterion, Throughput};
use shoal_games::obstacle::evolution::Evolution;
use shoal_games::obstacle::experiments::{SWEEP_RUNS, thesis_sweep};
use shoal_games::obstacle::montecarlo::{Control, run_sweep, unit_rng};

fn kernel(c: &mut Criterion) {
    let ev = Evolution::new(10, 0.9, 4.0, 10_000).expect("valid point");
    let mut g = c.benchmark_group("games_obstacle");
    g.throughput(Throughput::Elements(10_000));
    let mut run = 0u64;
    g.bench_function("evolution_n10_10k_tasks", |b| {
        b.iter(|| {
            run += 1;
            black_box(ev.summary(&mut unit_rng(1, 0, run)))
        })
    });
    g.finish();
}

/// CPU time (user + system) of this process in seconds, from
/// /proc/self/stat (Linux; clock ticks of 1/100 s). The machine is shared
/// with other builds, so tasks per CPU-second is the load-independent rate.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn python_with_numpy() -> Option<String> {
    let mut candidates = Vec::new();
    if let Ok(p) = std::env::var("SHOAL_PYTHON") {
        candidates.push(p);
    }
    let venv = Path::new(env!("CARGO_MANIFEST_DIR")).join(".venv/bin/python");
    candidates.push(venv.to_string_lossy().into_owned());
    candidates.push("python3".to_string());
    candidates.into_iter().find(|p| {
        Command::new(p)
            .args(["-c", "import numpy"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

fn numpy_rate() -> Option<f64> {
    let py = python_with_numpy()?;
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/games_obstacle_numpy.py");
    let out = Command::new(&py)
        .arg(script)
        .args(["10", "0.9", "0.4", "2000", "100", "1"])
        .output()
        .ok()?;
    if !out.status.success() {
        return None;
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).ok()?;
    v["tasks_per_second"].as_f64()
}

fn report() {
    let points = thesis_sweep().expect("thesis grid");
    // Slice on one core.
    let slice_runs = env_u64("SHOAL_BENCH_SLICE_RUNS", 2);
    let one = run_sweep(
        &points,
        slice_runs,
        1,
        Control {
            threads: Some(1),
            ..Default::default()
        },
    )
    .expect("slice");
    let per_core = one.total_tasks as f64 / one.wall_seconds;
    println!(
        "games_obstacle: one core, thesis grid x {slice_runs} runs: {} tasks in {:.2} s = {:.1} M tasks/s per core ({:.1} ns/task)",
        one.total_tasks,
        one.wall_seconds,
        per_core / 1e6,
        1e9 / per_core
    );
    // Full sweep on all cores.
    if std::env::var("SHOAL_BENCH_QUICK").is_err() {
        let runs = env_u64("SHOAL_BENCH_SWEEP_RUNS", SWEEP_RUNS);
        let cpu0 = cpu_seconds();
        let t0 = Instant::now();
        let full = run_sweep(&points, runs, 1, Control::default()).expect("sweep");
        let wall = t0.elapsed().as_secs_f64();
        if let (Some(a), Some(b)) = (cpu0, cpu_seconds()) {
            let cpu = b - a;
            println!(
                "games_obstacle: sweep CPU time {cpu:.2} s = {:.1} M tasks per CPU-second; on 2 idle cores: ~{:.1} s wall",
                full.total_tasks as f64 / cpu / 1e6,
                cpu / 2.0
            );
        }
        println!(
            "games_obstacle: sweep of {} tasks ({} runs/point) on {} threads: wall {:.2} s = {:.1} M tasks/s total, {:.1} M tasks/s per core",
            full.total_tasks,
            runs,
            full.threads,
            wall,
            full.total_tasks as f64 / wall / 1e6,
            full.total_tasks as f64 / wall / 1e6 / full.threads as f64
        );
    }
    // NumPy baseline, vectorised over runs.
    match numpy_rate() {
        Some(np_rate) => {
            let ev = Evolution::new(10, 0.9, 4.0, 2000).expect("valid point");
            let t0 = Instant::now();
            for r in 0..100 {
                black_box(ev.summary(&mut unit_rng(1, 0, r)));
            }
            let rust_rate = 200_000.0 / t0.elapsed().as_secs_f64();
            println!(
                "games_obstacle: slice N=10 lambda=0.9 T=0.4N 100 runs x 2000 tasks, one core: numpy {:.2} M tasks/s, rust {:.1} M tasks/s, ratio {:.0}x",
                np_rate / 1e6,
                rust_rate / 1e6,
                rust_rate / np_rate
            );
        }
        None => println!("games_obstacle: no python3 with numpy found; numpy ratio skipped"),
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    kernel(&mut c);
    c.final_summary();
    let args: Vec<String> = std::env::args().collect();
    if !args.iter().any(|a| a == "--test" || a == "--list") {
        report();
    }
}
