//! Benchmark of the formation phase dynamics (thesis ch. 4, eq. 4.4).
//!
//! 1. criterion: one RK4 step on diamond graphs (section 4.2.1) of
//!    n = 14 (Fig. 4.3), ~10^4 and ~10^6 fish, serial and rayon-parallel;
//!    criterion's elements/s is oscillator-steps per second;
//! 2. a summary table of oscillator-steps per second measured in this run,
//!    beside the vectorised NumPy/SciPy sparse RK4 of
//!    `benches/formation_numpy.py` on the same graph (checked to agree with
//!    the Rust integration to 1e-9 after 20 steps), and the ratio at
//!    n ~ 10^4 (target: >= 10); at n ~ 10^4 also the opt-in angle-addition
//!    kernels (f64 and f32, dispatched and forced AVX2) beside the NumPy
//!    `diagonals` and `diagonals32` (float32) forms, NumPy's SIMD targets
//!    printed with each; where NumPy uses AVX-512 the improved forms run
//!    again restricted to AVX2 (`NPY_DISABLE_CPU_FEATURES`);
//! 3. the issue-16 comparison like for like on AVX2: the forced-AVX2 Rust
//!    kernels over the AVX2 NumPy forms, each right before its baseline, in
//!    5 rounds (median and every round: this VM's speed drifts within
//!    minutes).
//!
//! The interpreter is `$SHOAL_PYTHON`, else `.venv/bin/python`, else
//! `python3`, whichever imports numpy and scipy; without one the table says
//! so. `SHOAL_BENCH_QUICK=1` skips the n ~ 10^6 criterion cases.
//!
//! Run: `cargo bench --bench formation -- --warm-up-time 1 --measurement-time 3`.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput};
use shoal_formation::dynamics::{AngleAdditionRk4, Isa, Parallelism, PhaseModel, Precision, Rk4};
use shoal_formation::formation::Formation;
use shoal_formation::rng;

/// A diamond of `cols` columns alternating `width` and `width + 1` fish.
fn diamond(cols: usize, width: usize) -> Formation {
    let lengths: Vec<usize> = (0..cols).map(|c| width + (c % 2)).collect();
    Formation::diamond(&lengths).expect("valid diamond")
}

fn cases() -> Vec<(&'static str, Formation)> {
    let mut v = vec![
        (
            "n14",
            Formation::diamond(&[2, 3, 4, 3, 2]).expect("Fig. 4.3"),
        ),
        ("n1e4", diamond(100, 99)),
    ];
    if std::env::var("SHOAL_BENCH_QUICK").is_err() {
        v.push(("n1e6", diamond(1000, 999)));
    }
    v
}

const DT: f64 = 0.01;

fn model_of(f: &Formation) -> PhaseModel {
    PhaseModel::new(f.graph(), 4.69, 1.0).expect("valid model")
}

fn kernel(c: &mut Criterion) {
    let mut g = c.benchmark_group("formation_rk4");
    for (name, f) in cases() {
        let model = model_of(&f);
        let n = f.len();
        g.throughput(Throughput::Elements(n as u64));
        if n > 100_000 {
            g.sample_size(10);
        }
        for (pname, par) in [
            ("serial", Parallelism::Serial),
            ("rayon", Parallelism::Rayon),
        ] {
            let mut theta = rng::initial_phases(1, 0, n);
            let mut rk = Rk4::new(n, par);
            g.bench_function(BenchmarkId::new(pname, format!("{name}_{n}")), |b| {
                b.iter(|| {
                    rk.step(&model, black_box(&mut theta), DT).expect("step");
                })
            });
        }
    }
    g.finish();
}

/// CPU time of the calling thread in seconds (/proc/thread-self/schedstat).
fn thread_cpu_s() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

/// Steps between two resyncs of the angle-addition kernels here.
const RESYNC: u32 = 64;

/// Oscillator-steps per second of `par` on `f`, timed over ~`secs`: (wall
/// clock, per CPU second of this thread; the latter only for serial runs).
fn rust_rate(f: &Formation, par: Parallelism, isa: Isa, secs: f64) -> (f64, Option<f64>) {
    let model = model_of(f);
    let n = f.len();
    let mut theta = rng::initial_phases(1, 0, n);
    let mut rk = Rk4::new(n, par);
    rk.set_isa(isa).expect("instruction set");
    rate(n, par, secs, || {
        rk.step(&model, &mut theta, DT).expect("step")
    })
}

/// [`rust_rate`] of the angle-addition kernel in `p` on `isa` (serial):
/// CPU rate, and max |phase difference| from the exact kernel after 1000
/// steps.
fn fast_rate(f: &Formation, p: Precision, isa: Isa, secs: f64) -> (Option<f64>, f64) {
    let model = model_of(f);
    let n = f.len();
    let th0 = rng::initial_phases(1, 0, n);
    let mut k =
        AngleAdditionRk4::new(&model, &th0, RESYNC, p, Parallelism::Serial).expect("kernel");
    k.set_isa(isa).expect("instruction set");
    let mut exact = th0.clone();
    let mut rk = Rk4::new(n, Parallelism::Serial);
    for _ in 0..1000 {
        k.step(&model, DT).expect("step");
        rk.step(&model, &mut exact, DT).expect("step");
    }
    let diff = max_diff(k.phases(), &exact);
    let (_, cpu) = rate(n, Parallelism::Serial, secs, || {
        k.step(&model, DT).expect("step")
    });
    (cpu, diff)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// Times `step` (n oscillators) over ~`secs` after 10 warm-up steps.
fn rate(n: usize, par: Parallelism, secs: f64, mut step: impl FnMut()) -> (f64, Option<f64>) {
    for _ in 0..10 {
        step();
    }
    let batch = (1_000_000 / n).max(1);
    let c0 = thread_cpu_s();
    let t0 = Instant::now();
    let mut steps = 0usize;
    while t0.elapsed() < Duration::from_secs_f64(secs) {
        for _ in 0..batch {
            step();
        }
        steps += batch;
    }
    let work = (n * steps) as f64;
    let wall = work / t0.elapsed().as_secs_f64();
    let cpu = match (par, c0, thread_cpu_s()) {
        (Parallelism::Serial, Some(a), Some(b)) if b > a => Some(work / (b - a)),
        _ => None,
    };
    (wall, cpu)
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
            .args(["-c", "import numpy, scipy.sparse"])
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

fn write(path: PathBuf, bytes: impl IntoIterator<Item = u8>) {
    std::fs::write(path, bytes.into_iter().collect::<Vec<u8>>()).expect("write bench file");
}

/// Runs the NumPy implementation on `f` ([`NumpyRun`]); `avx2_only`
/// restricts NumPy to its AVX2 kernels ([`NUMPY_ABOVE_AVX2`]).
/// `mode`: `csr` (sparse mat-vecs), `diagonals` (the improved form:
/// shifted slices, one tan per stage, in place; issue 16) or
/// `diagonals32` (the same in float32).
/// The NumPy SIMD targets above AVX2 that [`numpy_rate`] disables for the
/// AVX2 comparison (`NPY_DISABLE_CPU_FEATURES`, NumPy >= 2.4 names).
const NUMPY_ABOVE_AVX2: &str = "X86_V4 AVX512_ICL";

/// A NumPy run: (osc-steps/s wall, per CPU second, max |difference| from
/// the Rust RK4 after 20 steps, NumPy's SIMD targets in use).
struct NumpyRun {
    wall: f64,
    cpu: f64,
    diff: f64,
    simd: String,
}

fn numpy_rate(
    py: &str,
    f: &Formation,
    secs: f64,
    mode: &str,
    avx2_only: bool,
) -> Result<NumpyRun, String> {
    let dir = std::env::temp_dir().join(format!(
        "shoal-formation-bench-{}-{mode}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let g = f.graph();
    let (off, nb) = g.csr();
    let n = f.len();
    let th0 = rng::initial_phases(1, 0, n);
    write(
        dir.join("offsets.u32"),
        off.iter().flat_map(|x| x.to_le_bytes()),
    );
    write(
        dir.join("neighbours.u32"),
        nb.iter().flat_map(|x| x.to_le_bytes()),
    );
    write(
        dir.join("theta0.f64"),
        th0.iter().flat_map(|x| x.to_le_bytes()),
    );
    write(
        dir.join("params.f64"),
        [4.69f64, 1.0, DT].iter().flat_map(|x| x.to_le_bytes()),
    );
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/formation_numpy.py");
    let mut cmd = Command::new(py);
    if avx2_only {
        cmd.env("NPY_DISABLE_CPU_FEATURES", NUMPY_ABOVE_AVX2);
    }
    let out = cmd
        .arg(&script)
        .arg(&dir)
        .arg("20")
        .arg(secs.to_string())
        .arg(mode)
        .output()
        .map_err(|e| e.to_string())?;
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let field = |key: &str| -> Result<f64, String> {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .and_then(|v| v.trim().parse().ok())
            .ok_or_else(|| format!("unexpected output: {text}"))
    };
    let rate = field("osc_steps_per_s=")?;
    let cpu_rate = field("osc_steps_per_cpu_s=")?;
    let simd = text
        .lines()
        .find_map(|l| l.strip_prefix("simd="))
        .unwrap_or("?")
        .to_string();
    let bytes = std::fs::read(dir.join("numpy_final.f64")).map_err(|e| e.to_string())?;
    let np_final: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    let model = model_of(f);
    let mut theta = th0;
    let mut rk = Rk4::new(n, Parallelism::Serial);
    for _ in 0..20 {
        rk.step(&model, &mut theta, DT).expect("step");
    }
    let diff = theta
        .iter()
        .zip(&np_final)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let _ = std::fs::remove_dir_all(&dir);
    Ok(NumpyRun {
        wall: rate,
        cpu: cpu_rate,
        diff,
        simd,
    })
}

fn summary() {
    println!();
    println!(
        "== formation: oscillator-steps per second (RK4, dt = {DT}, diamond graphs, this run)"
    );
    println!(
        "   threads available: {}",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    let py = python_with_numpy();
    let secs = 1.5;
    println!(
        "   wall = wall-clock rate; cpu = per CPU second of the measuring thread (robust to load)"
    );
    for (name, f) in cases() {
        let n = f.len();
        let (s, s_cpu) = rust_rate(&f, Parallelism::Serial, Isa::Best, secs);
        let (p, _) = rust_rate(&f, Parallelism::Rayon, Isa::Best, secs);
        let cpu = s_cpu.map_or("-".to_string(), |c| format!("{c:.3e}"));
        println!("   {name:>5} n = {n:>8}: serial wall {s:.3e} cpu {cpu}  rayon wall {p:.3e}");
        let big = n > 1000 && n <= 20_000;
        let mut fast = Vec::new();
        if big && Rk4::new(1, Parallelism::Serial).set_isa(Isa::X86V3).is_ok() {
            let (_, cpu) = rust_rate(&f, Parallelism::Serial, Isa::X86V3, secs);
            let c = cpu.map_or("-".to_string(), |c| format!("{c:.3e}"));
            println!("         exact kernel, forced AVX2: cpu {c}");
            // Compared with the f64 NumPy baselines below.
            fast.push((Precision::F64, "exact kernel AVX2".to_string(), cpu));
        }
        if big {
            for (p, isa, label) in [
                (Precision::F64, Isa::Best, "f64 dispatched"),
                (Precision::F64, Isa::X86V3, "f64 AVX2"),
                (Precision::F32, Isa::Best, "f32 dispatched"),
                (Precision::F32, Isa::X86V3, "f32 AVX2"),
            ] {
                let (cpu, diff) = fast_rate(&f, p, isa, secs);
                let c = cpu.map_or("-".to_string(), |c| format!("{c:.3e}"));
                println!(
                    "         angle addition {label:>14} (resync {RESYNC}): cpu {c} (max |diff| from exact after 1000 steps {diff:.1e})"
                );
                fast.push((p, format!("angle addition {label}"), cpu));
            }
        }
        if let (Some(py), true) = (&py, n <= 20_000) {
            // The modes, then (on a CPU where NumPy uses more than AVX2) the
            // improved forms again with NumPy restricted to AVX2: the
            // like-for-like baseline of the forced-AVX2 Rust kernels.
            let mut runs: Vec<(&str, bool)> = ["csr", "diagonals", "diagonals32"]
                .map(|m| (m, false))
                .into();
            let mut wide = false;
            let mut i = 0;
            while i < runs.len() {
                let (mode, avx2_only) = runs[i];
                i += 1;
                match numpy_rate(py, &f, secs, mode, avx2_only) {
                    Ok(run) => {
                        let diff = run.diff;
                        // float32 NumPy phases: ~1e-5 rad after 20 steps.
                        let tol = if mode == "diagonals32" { 1e-3 } else { 1e-9 };
                        assert!(diff < tol, "numpy ({mode}) and Rust RK4 disagree by {diff}");
                        let r_cpu = run.cpu;
                        let cpu_ratio =
                            s_cpu.map_or("-".to_string(), |c| format!("{:.1}x", c / r_cpu));
                        let label = if avx2_only {
                            format!("{mode} (AVX2 only)")
                        } else {
                            mode.to_string()
                        };
                        println!(
                            "         numpy {label:>9} [simd {}]: wall {:.3e} cpu {r_cpu:.3e} (agrees to {diff:.1e} after 20 steps); Rust serial / numpy: wall {:.1}x, cpu {cpu_ratio}",
                            run.simd,
                            run.wall,
                            s / run.wall
                        );
                        if !avx2_only && !wide && run.simd.contains("X86_V4") {
                            wide = true;
                            runs.push(("diagonals", true));
                            runs.push(("diagonals32", true));
                        }
                        for (p, flabel, cpu) in &fast {
                            let same = (*p == Precision::F32) == (mode == "diagonals32");
                            if let (true, true, Some(c)) = (same, mode != "csr", cpu) {
                                println!(
                                    "           {flabel} / numpy {label}: cpu {:.1}x",
                                    c / r_cpu
                                );
                            }
                        }
                    }
                    Err(e) => println!("   numpy ({mode}) run failed: {e}"),
                }
            }
            if big {
                like_for_like(py, &f, wide);
            }
        }
    }
    if py.is_none() {
        println!("   numpy/scipy not found (set SHOAL_PYTHON): the numpy ratio was not measured");
    }
}

/// Rounds of [`like_for_like`].
const ROUNDS: usize = 5;

/// The issue-16 comparison on AVX2, robust to this VM's drifting speed:
/// [`ROUNDS`] rounds; in each, every forced-AVX2 Rust kernel is timed
/// (0.5 s) right before its NumPy baseline (the improved form, restricted
/// to AVX2 when `wide`, i.e. when NumPy would otherwise use AVX-512,
/// 0.5 s), and their ratio taken; then the median and the range.
fn like_for_like(py: &str, f: &Formation, wide: bool) {
    let secs = 0.5;
    let kernels: [(&str, Option<Precision>, &str); 3] = [
        ("exact kernel AVX2", None, "diagonals"),
        ("angle addition f64 AVX2", Some(Precision::F64), "diagonals"),
        (
            "angle addition f32 AVX2",
            Some(Precision::F32),
            "diagonals32",
        ),
    ];
    let mut ratios: Vec<Vec<f64>> = vec![Vec::new(); kernels.len()];
    for _ in 0..ROUNDS {
        for (k, (_, p, mode)) in kernels.iter().enumerate() {
            let rust = match p {
                None => rust_rate(f, Parallelism::Serial, Isa::X86V3, secs).1,
                Some(p) => fast_rate(f, *p, Isa::X86V3, secs).0,
            };
            let base = numpy_rate(py, f, secs, mode, wide).ok().map(|r| r.cpu);
            if let (Some(r), Some(b)) = (rust, base) {
                ratios[k].push(r / b);
            }
        }
    }
    let numpy = if wide {
        "NumPy restricted to AVX2"
    } else {
        "NumPy"
    };
    println!(
        "   like for like on AVX2 (forced-AVX2 Rust / {numpy}, CPU time; {ROUNDS} rounds, each kernel right before its baseline, 0.5 s each):"
    );
    for ((label, _, mode), mut r) in kernels.iter().zip(ratios) {
        if r.is_empty() {
            println!("         {label} / numpy {mode}: not measured");
            continue;
        }
        r.sort_by(f64::total_cmp);
        let list: Vec<String> = r.iter().map(|x| format!("{x:.1}")).collect();
        println!(
            "         {label} / numpy {mode}: median {:.1}x (rounds, sorted: {})",
            r[r.len() / 2],
            list.join(", ")
        );
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    kernel(&mut c);
    c.final_summary();
    summary();
}
