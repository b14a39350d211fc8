//! Float kernels shared by the firmware and the simulator (`no_std`).
//!
//! [`sincos`] is the one sine/cosine of the crate. Its fast path is a
//! branch-free Cody-Waite reduction to [-pi/4, pi/4] followed by the fdlibm
//! minimax polynomials in explicit fused multiply-adds, written so that
//! LLVM vectorizes [`sincos_block`]. A fused multiply-add is correctly
//! rounded wherever it runs (AVX2/AVX-512 instructions, the C library,
//! `libm::fma` on the firmware), so the scalar and vector paths and the
//! robots give identical bits. On x86 CPUs without FMA (before 2013) the
//! simulators fall back to the software `fma` and run ~10x slower.
//! Arguments with |x| > [`FAST_LIMIT`] (and NaN/inf) fall back to `libm`.
//!
//! Accuracy (checked in the tests against `libm` on 10^6 points): absolute
//! error <= 2.3e-16 for |x| <= 100 and <= 4e-16 up to |x| = [`FAST_LIMIT`]
//! (the reduction error grows like |k| * 8.5e-32 with k = round(2x/pi)).

/// Largest |x| that takes the polynomial path: k = round(2x/pi) < 2^20 keeps
/// k * PIO2_1 and k * PIO2_2 exact (33-bit constants).
pub const FAST_LIMIT: f64 = 1.5e6;

const FRAC_2_PI: f64 = core::f64::consts::FRAC_2_PI;
/// 1.5 * 2^52: adding it rounds to an integer (ties to even) in the low bits.
const MAGIC: f64 = 6_755_399_441_055_744.0;
// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 + ..., first two with 33 significant bits
// (fdlibm's e_rem_pio2.c).
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_5e-21;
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

/// `a * b + c` with one rounding (IEEE fused multiply-add). Correctly
/// rounded everywhere, so the hardware instruction (AVX2/AVX-512 inside
/// the simulators' dispatch), the C library's `fma` and `libm::fma` (no_std,
/// the firmware) all give the same bits.
#[inline(always)]
fn fma(a: f64, b: f64, c: f64) -> f64 {
    #[cfg(feature = "std")]
    {
        a.mul_add(b, c)
    }
    #[cfg(not(feature = "std"))]
    {
        libm::fma(a, b, c)
    }
}

/// The polynomial path (valid for |x| <= FAST_LIMIT), branch-free.
#[inline(always)]
fn sincos_poly(x: f64) -> (f64, f64) {
    let t = fma(x, FRAC_2_PI, MAGIC);
    let q = t.to_bits() & 3;
    let k = t - MAGIC;
    // k * PIO2_1 and k * PIO2_2 are exact (33-bit constants, |k| < 2^20).
    let r = fma(-k, PIO2_3, fma(-k, PIO2_2, fma(-k, PIO2_1, x)));
    let z = r * r;
    let sp = fma(z, fma(z, fma(z, fma(z, fma(z, S6, S5), S4), S3), S2), S1);
    let cp = fma(z, fma(z, fma(z, fma(z, fma(z, C6, C5), C4), C3), C2), C1);
    let ps = fma(r * z, sp, r);
    let pc = fma(z * z, cp, fma(-0.5, z, 1.0));
    let sb = ps.to_bits();
    let cb = pc.to_bits();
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

/// `x mod 2 pi` in `[0, 2 pi)`.
#[inline]
pub fn wrap_2pi(x: f64) -> f64 {
    let tau = core::f64::consts::TAU;
    let r = x - tau * libm::floor(x / tau);
    if r >= tau || r < 0.0 { 0.0 } else { r }
}

/// The antiphase error of one neighbour pair: `|(d mod 2 pi) - pi|` in
/// `[0, pi]`, zero exactly when `d = pi + 2 k pi` (eq. 4.8).
#[inline]
pub fn antiphase_error(d: f64) -> f64 {
    (wrap_2pi(d) - core::f64::consts::PI).abs()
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

    /// The firmware's `libm::fma` and the host's `f64::mul_add` (hardware
    /// or C library) are both correctly rounded: same bits, so [`sincos`]
    /// is the same function on board and in the simulators.
    #[test]
    fn software_and_hardware_fma_agree_bitwise() {
        let mut s = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            // Finite values over many binades, both signs.
            let e = (s >> 52) % 200;
            f64::from_bits((s & 0x800F_FFFF_FFFF_FFFF) | ((e + 923) << 52))
        };
        for _ in 0..200_000 {
            let (a, b, c) = (next(), next(), next());
            assert_eq!(
                libm::fma(a, b, c).to_bits(),
                a.mul_add(b, c).to_bits(),
                "{a} {b} {c}"
            );
        }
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

    #[test]
    fn antiphase_error_values() {
        use core::f64::consts::PI;
        assert!(antiphase_error(PI) < 1e-15);
        assert!(antiphase_error(-PI) < 1e-15);
        assert!(antiphase_error(3.0 * PI) < 1e-14);
        assert!((antiphase_error(0.0) - PI).abs() < 1e-15);
        assert!((antiphase_error(PI / 2.0) - PI / 2.0).abs() < 1e-15);
        assert!(wrap_2pi(-1e-20) < core::f64::consts::TAU);
    }
}
