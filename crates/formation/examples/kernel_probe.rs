//! Timing probe of the RK4 kernel at n ~ 10^4 (development aid; run in release).
use std::hint::black_box;
use std::time::Instant;

use shoal_formation::dynamics::{Parallelism, PhaseModel, Rk4};
use shoal_formation::formation::Formation;
use shoal_formation::math::sincos_block;
use shoal_formation::rng;

/// CPU time of this thread (ns), from /proc/thread-self/schedstat.
fn cpu_ns() -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(f64::NAN)
}

fn main() {
    let lengths: Vec<usize> = (0..100).map(|c| 99 + (c % 2)).collect();
    let f = Formation::diamond(&lengths).expect("diamond");
    let n = f.len();
    let model = PhaseModel::new(f.graph(), 4.69, 1.0).expect("model");
    let mut theta = rng::initial_phases(1, 0, n);
    let mut rk = Rk4::new(n, Parallelism::Serial);
    for round in 0..3 {
        let reps = 2000;
        let t = Instant::now();
        let c0 = cpu_ns();
        for _ in 0..reps {
            rk.step(&model, &mut theta, 0.01).expect("step");
        }
        let step = t.elapsed().as_secs_f64() / (reps * n) as f64 * 1e9;
        let cpu = (cpu_ns() - c0) / (reps * n) as f64;
        let x = theta.clone();
        let (mut sin, mut cos) = (vec![0.0; n], vec![0.0; n]);
        let t = Instant::now();
        for _ in 0..reps {
            for ((xb, sb), cb) in black_box(&x)
                .chunks(256)
                .zip(sin.chunks_mut(256))
                .zip(cos.chunks_mut(256))
            {
                sincos_block(xb, sb, cb);
            }
            black_box((&mut sin, &mut cos));
        }
        let sc = t.elapsed().as_secs_f64() / (reps * n) as f64 * 1e9;
        struct Pass<'a>(&'a [f64], &'a mut [f64], &'a mut [f64]);
        impl pulp::WithSimd for Pass<'_> {
            type Output = ();
            #[inline(always)]
            fn with_simd<S: pulp::Simd>(self, _s: S) {
                for ((xb, sb), cb) in self
                    .0
                    .chunks(256)
                    .zip(self.1.chunks_mut(256))
                    .zip(self.2.chunks_mut(256))
                {
                    sincos_block(xb, sb, cb);
                }
            }
        }
        let t = Instant::now();
        for _ in 0..reps {
            pulp::Arch::new().dispatch(Pass(black_box(&x), &mut sin, &mut cos));
            black_box((&mut sin, &mut cos));
        }
        let scd = t.elapsed().as_secs_f64() / (reps * n) as f64 * 1e9;
        println!(
            "round {round}: rk4 step {step:.2} ns/osc wall, {cpu:.2} ns/osc cpu, sincos_block (no dispatch) {sc:.2} ns/elem, dispatched {scd:.2} ns/elem"
        );
    }
}
