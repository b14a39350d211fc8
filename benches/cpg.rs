//! ns per step of the CPGs (issue 2, "Benchmark"): the linear CPG with the
//! exact stepper and with RK4, and Ijspeert's CPG with RK4, for N = 3 and
//! N = 10 joints, in f32 and f64; every step also computes the outputs
//! theta. After the criterion groups a plain timing loop prints a summary
//! table with the ratio Ijspeert RK4 / linear exact.
//!
//! `cargo bench --bench cpg -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;
use std::time::Instant;

use criterion::{BenchmarkId, Criterion};
use shoal_cpg::{Command, Cpg, IjspeertCpg, Integrator, LinearCpg, Real};

fn command<T: Real, const N: usize>() -> Command<T, N> {
    let biases: [T; N] = core::array::from_fn(|i| T::of(-0.5 * i as f64));
    Command::new(T::of(1.0), [T::of(0.5); N], [T::zero(); N], &biases[1..]).expect("valid")
}

fn linear<T: Real, const N: usize>(integrator: Integrator) -> LinearCpg<T, N> {
    LinearCpg::new(command::<T, N>())
        .expect("valid")
        .with_integrator(integrator)
}

fn ijspeert<T: Real, const N: usize>() -> IjspeertCpg<T, N> {
    IjspeertCpg::new(command::<T, N>()).expect("valid")
}

/// One step plus the outputs.
#[inline(always)]
fn step<T: Real, const N: usize, C: Cpg<T, N>>(c: &mut C, dt: T) -> [T; N] {
    c.step(dt).expect("valid dt");
    c.theta()
}

fn bench_one<T: Real, const N: usize, C: Cpg<T, N>>(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    mut c: C,
) {
    let dt = T::of(1e-3);
    g.bench_function(BenchmarkId::new(name, N), |b| {
        b.iter(|| black_box(step(&mut c, black_box(dt))))
    });
}

fn criterion_groups(cr: &mut Criterion) {
    {
        let mut g = cr.benchmark_group("cpg_f64");
        bench_one(&mut g, "linear_exact", linear::<f64, 3>(Integrator::Exact));
        bench_one(&mut g, "linear_rk4", linear::<f64, 3>(Integrator::Rk4));
        bench_one(&mut g, "ijspeert_rk4", ijspeert::<f64, 3>());
        bench_one(&mut g, "linear_exact", linear::<f64, 10>(Integrator::Exact));
        bench_one(&mut g, "linear_rk4", linear::<f64, 10>(Integrator::Rk4));
        bench_one(&mut g, "ijspeert_rk4", ijspeert::<f64, 10>());
        g.finish();
    }
    {
        let mut g = cr.benchmark_group("cpg_f32");
        bench_one(&mut g, "linear_exact", linear::<f32, 3>(Integrator::Exact));
        bench_one(&mut g, "linear_rk4", linear::<f32, 3>(Integrator::Rk4));
        bench_one(&mut g, "ijspeert_rk4", ijspeert::<f32, 3>());
        bench_one(&mut g, "linear_exact", linear::<f32, 10>(Integrator::Exact));
        bench_one(&mut g, "linear_rk4", linear::<f32, 10>(Integrator::Rk4));
        bench_one(&mut g, "ijspeert_rk4", ijspeert::<f32, 10>());
        g.finish();
    }
}

/// Median over 7 repetitions of the ns per step of `steps` steps.
fn time<T: Real, const N: usize, C: Cpg<T, N> + Clone>(c: &C, steps: usize) -> f64 {
    let dt = T::of(1e-3);
    let mut v: Vec<f64> = (0..7)
        .map(|_| {
            let mut c = c.clone();
            let t0 = Instant::now();
            for _ in 0..steps {
                black_box(step(&mut c, black_box(dt)));
            }
            t0.elapsed().as_nanos() as f64 / steps as f64
        })
        .collect();
    v.sort_by(f64::total_cmp);
    v[3]
}

fn row<T: Real, const N: usize>(ty: &str) {
    let steps = 200_000;
    let e = time(&linear::<T, N>(Integrator::Exact), steps);
    let r = time(&linear::<T, N>(Integrator::Rk4), steps);
    let i = time(&ijspeert::<T, N>(), steps);
    println!(
        "| {ty} | {N:>2} | {e:>8.1} | {r:>8.1} | {i:>8.1} | {:>5.1}x |",
        i / e
    );
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    criterion_groups(&mut c);
    c.final_summary();
    println!();
    println!("Summary (median of 7 x 200000 steps, ns per step incl. theta):");
    println!("| type | N | linear exact | linear RK4 | Ijspeert RK4 | Ijspeert / exact |");
    println!("|---|---|---|---|---|---|");
    row::<f64, 3>("f64");
    row::<f64, 10>("f64");
    row::<f32, 3>("f32");
    row::<f32, 10>("f32");
}
