//! Timing probe of the kernel components (development aid; run in release).
use std::hint::black_box;
use std::time::Instant;

use shoal_formation::math::{sincos, sincos_block};

fn main() {
    let n = 10_000;
    let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37) % 7.0).collect();
    let mut out = vec![[0.0; 2]; n];
    let reps = 2000;
    let t = Instant::now();
    for _ in 0..reps {
        for (xb, ob) in black_box(&x).chunks(256).zip(out.chunks_mut(256)) {
            sincos_block(xb, ob);
        }
        black_box(&mut out);
    }
    let el = t.elapsed().as_secs_f64();
    println!("sincos_block: {:.2} ns/elem", el / (reps * n) as f64 * 1e9);
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..reps {
        for &v in black_box(&x) {
            let (s, c) = sincos(v);
            acc += s + c;
        }
    }
    let el = t.elapsed().as_secs_f64();
    println!(
        "sincos scalar: {:.2} ns/elem ({acc})",
        el / (reps * n) as f64 * 1e9
    );
    let t = Instant::now();
    let mut acc = 0.0;
    for _ in 0..reps / 4 {
        for &v in black_box(&x) {
            let (s, c) = v.sin_cos();
            acc += s + c;
        }
    }
    let el = t.elapsed().as_secs_f64();
    println!(
        "std sin_cos: {:.2} ns/elem ({acc})",
        el / (reps / 4 * n) as f64 * 1e9
    );
}
