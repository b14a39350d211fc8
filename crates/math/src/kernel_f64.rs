//! The `f64` sine/cosine: a branch-free Cody-Waite reduction to
//! [-pi/4, pi/4] followed by fdlibm's minimax polynomials (k_sin.c,
//! k_cos.c) in plain multiplies and adds, written so that LLVM vectorizes
//! [`sincos_block`].
//!
//! Why no fused multiply-add: an FMA is correctly rounded wherever it runs,
//! but outside a kernel compiled for `x86-v3` a `mul_add` on x86-64 is a
//! call to the C library (1.8x the instructions of a CPG step, measured),
//! and firmware without an `f64` FPU emulates it in software. Plain IEEE
//! multiplies and adds give the same bits in scalar code, in LLVM's vector
//! code and on every target (Rust never contracts `a * b + c`).
//!
//! Arguments with |x| > [`FAST_LIMIT`] (and NaN/inf) fall back to `libm`.
//!
//! Accuracy (checked in the tests against `libm` on 10^6 points): absolute
//! error <= 2.3e-16 for |x| <= 100 and <= 4e-16 up to |x| = [`FAST_LIMIT`]
//! (the reduction error grows like |k| * 8.5e-32 with k = round(2x/pi)).

/// k * PIO2_1 and k * PIO2_2 exact (33-bit constants).
pub const FAST_LIMIT: f64 = 1.5e6;

const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI;
/// 1.5 * 2^52: adding it rounds to an integer (ties to even) in the low bits.
const MAGIC: f64 = 6_755_399_441_055_744.0;
// pi/2 = PIO2_1 + PIO2_2 + PIO2_2T to ~2^-120, the first two with 33
// significant bits (fdlibm's e_rem_pio2.c: pio2_1, pio2_2, pio2_2t).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_6e-21;
// fdlibm k_sin.c / k_cos.c minimax coefficients on [-pi/4, pi/4].
const S1: f64 = -0.166_666_666_666_666_32;
const S2: f64 = 0.008_333_333_333_322_49;
const S3: f64 = -0.000_198_412_698_298_579_5;
const S4: f64 = 2.755_731_370_707_006_8e-6;
const S5: f64 = -2.505_076_025_340_686_3e-8;
const S6: f64 = 1.589_690_995_211_55e-10;
const C1: f64 = 0.041_666_666_666_666_6;
const C2: f64 = -0.001_388_888_888_887_411;
const C3: f64 = 2.480_158_728_947_673e-5;
const C4: f64 = -2.755_731_435_139_066_3e-7;
const C5: f64 = 2.087_572_321_298_175e-9;
const C6: f64 = -1.135_964_755_778_819_5e-11;

/// The polynomial path (valid for |x| <= FAST_LIMIT), branch-free: every
/// operation a plain IEEE multiply or add (no FMA, no contraction in Rust),
/// so the scalar code, the vector code LLVM makes of [`sincos_block`] and
/// every target give the same bits.
#[inline(always)]
fn sincos_poly(x: f64) -> (f64, f64) {
    let t = x * FRAC_2_PI + MAGIC;
    // t = MAGIC + k with ulp(t) = 1: the low bits of t are k's.
    let q = t.to_bits() & 3;
    let k = t - MAGIC;
    // k * PIO2_1 and k * PIO2_2 are exact (33-bit constants, |k| < 2^20),
    // and so are the first two differences.
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_2T;
    let z = r * r;
    let ps = r + r * z * (S1 + z * (S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)))));
    let pc = 1.0 - 0.5 * z + z * z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let sb = ps.to_bits();
    let cb = pc.to_bits();
    // Quadrant q: (sin, cos) = (s, c), (c, -s), (-s, -c), (-c, s).
    let swap = (q & 1).wrapping_neg();
    let s = ((sb & !swap) | (cb & swap)) ^ ((q & 2) << 62);
    let c = ((cb & !swap) | (sb & swap)) ^ (((q + 1) & 2) << 62);
    (f64::from_bits(s), f64::from_bits(c))
}

/// True when `x` takes the polynomial path (false for NaN).
#[inline(always)]
fn fast_ok(x: f64) -> bool {
    x.abs() <= FAST_LIMIT
}

/// `(sin x, cos x)`: the polynomial path for |x| <= [`FAST_LIMIT`], `libm`
/// otherwise (also for NaN and infinities, which give NaN).
#[inline]
pub fn sincos(x: f64) -> (f64, f64) {
    if fast_ok(x) {
        sincos_poly(x)
    } else {
        (libm::sin(x), libm::cos(x))
    }
}

/// Block size of [`sincos_block`] inside the simulators.
pub const BLOCK: usize = 256;

/// Writes `sin x_i` into `sin[i]` and `cos x_i` into `cos[i]` (structure of
/// arrays), bit-identical to calling [`sincos`] element by element, but
/// vectorized.
///
/// Lengths that differ are a programming error inside the crate; the
/// shortest length is used.
#[inline(always)]
pub fn sincos_block(x: &[f64], sin: &mut [f64], cos: &mut [f64]) {
    let mut big = false;
    for ((xi, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
        (*s, *c) = sincos_poly(*xi);
        big |= !fast_ok(*xi);
    }
    if big {
        for ((xi, s), c) in x.iter().zip(sin.iter_mut()).zip(cos.iter_mut()) {
            if !fast_ok(*xi) {
                (*s, *c) = (libm::sin(*xi), libm::cos(*xi));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sincos_matches_libm() {
        let mut worst_small = 0.0f64;
        let mut worst_big = 0.0f64;
        let mut state = 0x1234_5678_9abc_def0_u64;
        for i in 0..1_000_000u32 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (state >> 11) as f64 / (1u64 << 53) as f64;
            let (x, small) = if i % 2 == 0 {
                (200.0 * u - 100.0, true)
            } else {
                (2.0 * FAST_LIMIT * u - FAST_LIMIT, false)
            };
            let (s, c) = sincos(x);
            let e = (s - libm::sin(x)).abs().max((c - libm::cos(x)).abs());
            if small {
                worst_small = worst_small.max(e);
            } else {
                worst_big = worst_big.max(e);
            }
        }
        assert!(worst_small <= 2.3e-16, "{worst_small}");
        assert!(worst_big <= 4e-16, "{worst_big}");
    }

    #[test]
    fn sincos_special_points_and_fallback() {
        let (s, c) = sincos(0.0);
        assert_eq!((s, c), (0.0, 1.0));
        for k in -8..=8 {
            let x = f64::from(k) * core::f64::consts::FRAC_PI_2;
            let (s, c) = sincos(x);
            assert!((s - libm::sin(x)).abs() < 1e-16 && (c - libm::cos(x)).abs() < 1e-16);
        }
        let x = 1e9;
        assert_eq!(sincos(x), (libm::sin(x), libm::cos(x)));
        assert!(sincos(f64::NAN).0.is_nan());
        assert!(sincos(f64::INFINITY).1.is_nan());
    }

    #[test]
    fn block_equals_scalar_bitwise() {
        let xs: [f64; 7] = [0.3, -2.0, 1e7, 5.5, f64::NAN, -1e-300, 3.0e5];
        let (mut sin, mut cos) = ([0.0; 7], [0.0; 7]);
        sincos_block(&xs, &mut sin, &mut cos);
        for ((x, so), co) in xs.iter().zip(sin).zip(cos) {
            let (s, c) = sincos(*x);
            assert_eq!(s.to_bits(), so.to_bits());
            assert_eq!(c.to_bits(), co.to_bits());
        }
    }
}
