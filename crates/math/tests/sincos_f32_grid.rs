//! `sincos_f32` on a dense grid (the CPG outputs of issue 11, item 2, and
//! the formation laws' `f32` path): computed in `f32` only, checked against
//! `f64` sin/cos of the same input, around every multiple of pi/2 below
//! 1e4 (where the reduction cancels) and across the switch from the
//! Cody-Waite to the integer reduction at `FAST_LIMIT_F32`.

use shoal_math::{FAST_LIMIT_F32, sincos_f32 as sin_cos_f32};

/// Worst errors seen: absolute, in ulp of the exact result, and the input.
#[derive(Debug, Default)]
struct Worst {
    abs: f64,
    ulp: f64,
    abs_at: f32,
    ulp_at: f32,
    outside: usize,
    count: usize,
}

/// One ulp of the `f32` result nearest to `v` (v != 0).
fn ulp_f32(v: f64) -> f64 {
    let e = v.abs().log2().floor().max(-126.0);
    (e - 23.0).exp2()
}

impl Worst {
    fn check(&mut self, x: f32) {
        let (s, c) = sin_cos_f32(x);
        let xd = f64::from(x);
        let (es, ec) = (xd.sin(), xd.cos());
        for (got, exact) in [(s, es), (c, ec)] {
            let got = f64::from(got);
            if !(-1.0..=1.0).contains(&got) {
                self.outside += 1;
            }
            let e = (got - exact).abs();
            if e > self.abs {
                self.abs = e;
                self.abs_at = x;
            }
            if exact != 0.0 {
                let u = e / ulp_f32(exact);
                if u > self.ulp {
                    self.ulp = u;
                    self.ulp_at = x;
                }
            }
        }
        self.count += 1;
    }

    fn assert_within(&self, what: &str) {
        eprintln!("{what}: {self:?}");
        assert_eq!(self.outside, 0, "{what}: results outside [-1, 1]");
        // shoal_math::sincos_f32, measured over every finite f32 (its
        // exhaustive test): 5.0e-8 and 0.84 ulp.
        assert!(self.abs <= 5e-8, "{what}: max abs error {:e}", self.abs);
        assert!(self.ulp <= 0.84, "{what}: max error {} ulp", self.ulp);
    }
}

fn next_up(x: f32) -> f32 {
    if x >= 0.0 {
        f32::from_bits(x.to_bits() + 1)
    } else {
        f32::from_bits(x.to_bits() - 1)
    }
}

fn next_down(x: f32) -> f32 {
    -next_up(-x)
}

/// A dense grid: every f32 in [0, 2 pi] stepping by 97 ulp-indices, 2^21
/// evenly spaced points over [-1e4, 1e4], the f32 values around every
/// multiple of pi/2 below 1e4 (where the reduction cancels), and
/// tiny arguments.
#[test]
fn fast_sin_cos_f32_accuracy() {
    let mut w = Worst::default();
    let mut b = 0u32;
    while f32::from_bits(b) <= std::f32::consts::TAU {
        let x = f32::from_bits(b);
        w.check(x);
        w.check(-x);
        b += 97;
    }
    let n = 1 << 21;
    for k in 0..=n {
        let x = (-1.0e4 + 2.0e4 * k as f64 / n as f64) as f32;
        w.check(x);
    }
    for k in 1..=6366 {
        let x = (k as f64 * std::f64::consts::FRAC_PI_2) as f32;
        for y in [
            next_down(next_down(x)),
            next_down(x),
            x,
            next_up(x),
            next_up(next_up(x)),
        ] {
            w.check(y);
            w.check(-y);
        }
    }
    for x in [
        FAST_LIMIT_F32,
        next_up(FAST_LIMIT_F32),
        next_down(FAST_LIMIT_F32),
        0.0f32,
        -0.0,
        1e-30,
        1e-20,
        1e-10,
        1e-5,
        f32::MIN_POSITIVE,
        1e-45,
    ] {
        w.check(x);
        w.check(-x);
    }
    assert!(w.count > 3_000_000, "{}", w.count);
    w.assert_within("f32 sin/cos, dense grid");
}
