//! Runs K RK4 steps on the benchmark's diamond (n = 9950) for callgrind:
//! `rk4_steps K`. Instructions per oscillator-step are
//! (Ir(K2) - Ir(K1)) / ((K2 - K1) n). `rk4_steps K hash` prints a hash of
//! the final phases' bits on several graphs instead (bit-identity checks
//! across builds).
//!
//! `rk4_steps K KERNEL [avx2]` runs the opt-in angle-addition kernel
//! instead: KERNEL is `f64` or `f32` (resync every 64 steps), `avx2`
//! forces the x86-64-v3 path on an AVX-512 CPU; `rk4_steps K KERNEL hash`
//! prints its hashes.
use shoal_formation::dynamics::{AngleAdditionRk4, Isa, Parallelism, PhaseModel, Precision, Rk4};
use shoal_formation::formation::Formation;
use shoal_formation::graph::Graph;
use shoal_formation::rng;

fn diamond(cols: usize, width: usize) -> Formation {
    let lengths: Vec<usize> = (0..cols).map(|c| width + (c % 2)).collect();
    Formation::diamond(&lengths).expect("diamond")
}

/// The kernel: the exact one, or angle addition in a precision on an
/// instruction set.
#[derive(Clone, Copy)]
enum Kernel {
    Exact,
    Fast(Precision, Isa),
}

fn run(g: Graph, steps: usize, par: Parallelism, dt: f64, kernel: Kernel) -> Vec<f64> {
    let n = g.len();
    let model = PhaseModel::new(g, 4.69, 1.0).expect("model");
    let mut theta = rng::initial_phases(1, 0, n);
    if let Kernel::Fast(p, isa) = kernel {
        let mut f = AngleAdditionRk4::new(&model, &theta, 64, p, par).expect("kernel");
        f.set_isa(isa).expect("instruction set");
        for _ in 0..steps {
            f.step(&model, dt).expect("step");
        }
        return f.phases().to_vec();
    }
    let mut rk = Rk4::new(n, par);
    for _ in 0..steps {
        rk.step(&model, &mut theta, dt).expect("step");
    }
    theta
}

fn main() {
    let mut args = std::env::args().skip(1);
    let steps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(10);
    let mut next = args.next();
    let mut kernel = Kernel::Exact;
    if let Some(p) = match next.as_deref() {
        Some("f64") => Some(Precision::F64),
        Some("f32") => Some(Precision::F32),
        _ => None,
    } {
        next = args.next();
        let isa = if next.as_deref() == Some("avx2") {
            next = args.next();
            Isa::X86V3
        } else {
            Isa::Best
        };
        kernel = Kernel::Fast(p, isa);
    }
    if next.as_deref() == Some("hash") {
        // Irregular: node i hears (i * 7 + 3) % n, i + 1 and i + 2 on runs
        // of varying length, nothing for i % 97 == 0 (gathered reads).
        let n = 1500;
        let lists: Vec<Vec<usize>> = (0..n)
            .map(|i| {
                let mut l = Vec::new();
                if i % 97 != 0 {
                    l.push((i * 7 + 3) % n);
                    if (i / 13) % 3 != 0 {
                        l.push((i + 1) % n);
                    }
                    if (i / 5) % 2 == 0 {
                        l.push((i + 2) % n);
                    }
                }
                l.sort_unstable();
                l.dedup();
                l.retain(|&j| j != i);
                l
            })
            .collect();
        let ragged = Formation::diamond(&[5, 40, 3, 78, 1, 64, 9, 12, 51]).expect("ragged");
        let cases = [
            (
                "fig4.3",
                Formation::diamond(&[2, 3, 4, 3, 2])
                    .expect("fig 4.3")
                    .graph(),
                Parallelism::Serial,
            ),
            ("30x20", diamond(20, 30).graph(), Parallelism::Serial),
            ("9950", diamond(100, 99).graph(), Parallelism::Serial),
            ("ragged", ragged.graph(), Parallelism::Serial),
            (
                "irregular",
                Graph::from_neighbour_lists(&lists).expect("graph"),
                Parallelism::Serial,
            ),
            ("70k rayon", diamond(280, 250).graph(), Parallelism::Rayon),
        ];
        for (name, g, par) in cases {
            for dt in [0.01, 1e5] {
                let n = g.len();
                let th = run(g.clone(), steps, par, dt, kernel);
                let h = th.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
                    (h ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3)
                });
                println!("{name} n={n} dt={dt}: {h:016x}");
            }
        }
        return;
    }
    let theta = run(
        diamond(100, 99).graph(),
        steps,
        Parallelism::Serial,
        0.01,
        kernel,
    );
    println!("{}", theta.iter().sum::<f64>());
}
