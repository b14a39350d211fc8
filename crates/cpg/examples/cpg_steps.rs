//! Runs K steps of one CPG configuration, for instruction counting with
//! `valgrind --tool=callgrind` (see docs/performance.md):
//! `cpg_steps <linear_exact|linear_rk4|ijspeert_rk4> <f32|f64> <3|10> <K>`.
//! The per-step count is (count(K2) - count(K1)) / (K2 - K1).

use std::hint::black_box;

use shoal_cpg::{Command, Cpg, CpgError, IjspeertCpg, Integrator, LinearCpg, Real};

fn run<T: Real, const N: usize>(model: &str, k: usize) -> Result<(), CpgError> {
    let biases: [T; N] = core::array::from_fn(|i| T::of(-0.5 * i as f64));
    let cmd = Command::new(T::of(1.0), [T::of(0.5); N], [T::zero(); N], &biases[1..])?;
    let dt = T::of(1e-3);
    let mut acc = T::zero();
    match model {
        "linear_exact" | "linear_rk4" => {
            let integ = if model == "linear_exact" {
                Integrator::Exact
            } else {
                Integrator::Rk4
            };
            let mut c = LinearCpg::new(cmd)?.with_integrator(integ);
            for _ in 0..k {
                c.step(black_box(dt))?;
                acc = acc + black_box(c.theta())[N - 1];
            }
        }
        _ => {
            let mut c = IjspeertCpg::new(cmd)?;
            for _ in 0..k {
                c.step(black_box(dt))?;
                acc = acc + black_box(c.theta())[N - 1];
            }
        }
    }
    println!("{acc}");
    Ok(())
}

fn main() -> Result<(), CpgError> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        eprintln!("usage: cpg_steps <linear_exact|linear_rk4|ijspeert_rk4> <f32|f64> <3|10> <K>");
        std::process::exit(2);
    }
    let k: usize = a[4].parse().unwrap_or(1000);
    match (a[2].as_str(), a[3].as_str()) {
        ("f64", "3") => run::<f64, 3>(&a[1], k),
        ("f64", "10") => run::<f64, 10>(&a[1], k),
        ("f32", "3") => run::<f32, 3>(&a[1], k),
        _ => run::<f32, 10>(&a[1], k),
    }
}
