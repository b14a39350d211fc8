//! The CPG's sine/cosine is shoal-math's (one kernel per float type): the
//! re-exports and the `Real` trait dispatch. The kernels' accuracy is tested
//! in shoal-math.

use shoal_cpg::Real;
use shoal_cpg::real::sin_cos_f32;

/// The trait methods of `f32` are the `f32` kernel (so an `f32` CPG never
/// computes its outputs in `f64`), and `f64` has shoal-math's `f64` kernel.
#[test]
fn trait_dispatch() {
    for x in [0.3f32, -2.0, 17.5, 999.0] {
        assert_eq!(x.sin_cos_fast(), sin_cos_f32(x));
        assert_eq!(x.sin_cos_native(), sin_cos_f32(x));
    }
    for x in [0.3f64, -2.0, 17.5] {
        assert_eq!(x.sin_cos_fast(), shoal_cpg::real::sin_cos_f64(x));
        assert_eq!(x.sin_cos_native(), num_traits::Float::sin_cos(x));
    }
}

/// `f32::cos_array` (the vectorized outputs of eq. 3.4) gives the bits of
/// `sin_cos_f32(x).1` for every element: a dense grid over the Cody-Waite
/// range, the neighbourhoods of the multiples of pi/4 (quadrant changes),
/// both switches of path (2^-12, 6400) and the special values.
#[test]
fn cos_array_equals_sin_cos_f32_bitwise() {
    let mut xs: Vec<f32> = Vec::new();
    // Every f32 bit pattern with a stride: all exponents, both signs.
    let mut b: u32 = 0;
    while let Some(next) = b.checked_add(997) {
        xs.push(f32::from_bits(b));
        b = next;
    }
    // Around k pi/4 up to 6500 and around the thresholds.
    for k in 0..8300 {
        let c = k as f32 * core::f32::consts::FRAC_PI_4;
        let mut v = c;
        for _ in 0..8 {
            xs.push(v);
            xs.push(-v);
            v = f32::from_bits(v.to_bits() + 1);
        }
        let mut v = c;
        for _ in 0..8 {
            xs.push(v);
            v = f32::from_bits(v.to_bits().saturating_sub(1));
        }
    }
    for t in [f32::from_bits(0x3980_0000), 6400.0] {
        let mut v = f32::from_bits(t.to_bits() - 64);
        for _ in 0..128 {
            xs.push(v);
            xs.push(-v);
            v = f32::from_bits(v.to_bits() + 1);
        }
    }
    xs.extend([
        0.0,
        -0.0,
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        f32::MAX,
        f32::MIN,
    ]);
    // Blocks of 3 and 10 (the joint counts), so padding and the slow path
    // are exercised in every position.
    for chunk in xs.chunks_exact(10) {
        let a: [f32; 10] = chunk.try_into().unwrap();
        let got = f32::cos_array(&a);
        for (g, &v) in got.iter().zip(&a) {
            assert_eq!(g.to_bits(), sin_cos_f32(v).1.to_bits(), "x = {v:e}");
        }
        let a3: [f32; 3] = chunk[..3].try_into().unwrap();
        let got = f32::cos_array(&a3);
        for (g, &v) in got.iter().zip(&a3) {
            assert_eq!(g.to_bits(), sin_cos_f32(v).1.to_bits(), "x = {v:e}");
        }
    }
}
