//! The float abstraction: everything in the crate is generic over `f32` and
//! `f64` through [`Real`].

use core::fmt::{Debug, Display};
use num_traits::{Float, FloatConst};

/// A float type the CPGs can run in (`f32` on firmware, `f64` on a PC).
///
/// The math (`exp`, `sin`, `cos`, ...) comes from `num_traits::Float`: the
/// std implementation with the `std` feature, `libm` without it.
pub trait Real: Float + FloatConst + Default + Debug + Display + Send + Sync + 'static {
    /// Converts an `f64` constant (rounding to nearest for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` (exact for both implementations).
    fn as_f64(self) -> f64;
    /// (sin x, cos x) for the outputs theta_i (eq. 3.4): [`sin_cos_f64`]
    /// (the f32 version computes in f64 and rounds once).
    fn sin_cos_fast(self) -> (Self, Self);
}

/// 2 / pi.
const INV_PIO2: f64 = core::f64::consts::FRAC_2_PI;
/// pi/2 split in three (fdlibm's `pio2_1`, `pio2_2`, `pio2_2t`): the first
/// two have 33 significant bits, so `n * PIO2_1` and `n * PIO2_2` are exact
/// for |n| < 2^20.
const PIO2_1: f64 = 1.570_796_326_734_125_6;
const PIO2_2: f64 = 6.077_100_506_303_966e-11;
const PIO2_2T: f64 = 2.022_266_248_795_950_6e-21;
/// 1.5 * 2^52: adding and subtracting it rounds to the nearest integer.
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;
/// Largest |x| of the fast path (|n| < 2^20).
const FAST_LIMIT: f64 = 1.0e6;

/// sin and cos of `x` without a libm call: Cody-Waite reduction by pi/2
/// (three-part constant, exact products for |x| < 1e6) and fdlibm's
/// minimax kernels on [-pi/4, pi/4] (polynomial error < 2^-58).
///
/// Accuracy: absolute error below 3e-16 for |x| < 1e6 (checked against
/// `std` in the tests); beyond that, NaN and infinities it defers to
/// `num_traits::Float::sin_cos`. A CPG phase reaches 1e6 rad after 53 hours
/// at 3 Hz; [`CpgState::wrap_phases`](crate::CpgState::wrap_phases) keeps it small.
#[inline]
pub fn sin_cos_f64(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() >= FAST_LIMIT {
        return Float::sin_cos(x);
    }
    let n = (x * INV_PIO2 + ROUND_MAGIC) - ROUND_MAGIC;
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_2T;
    let z = r * r;
    let s = r + r
        * z
        * (-1.666_666_666_666_663_2e-1
            + z * (8.333_333_333_322_49e-3
                + z * (-1.984_126_982_985_795e-4
                    + z * (2.755_731_370_707_006_8e-6
                        + z * (-2.505_076_025_340_686_3e-8 + z * 1.589_690_995_211_55e-10)))));
    let c = 1.0 - 0.5 * z
        + z * z
            * (4.166_666_666_666_66e-2
                + z * (-1.388_888_888_887_411e-3
                    + z * (2.480_158_728_947_673e-5
                        + z * (-2.755_731_435_139_066_3e-7
                            + z * (2.087_572_321_298_175e-9 + z * -1.135_964_755_778_819_5e-11)))));
    match (n as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

impl Real for f64 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn as_f64(self) -> f64 {
        self
    }
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        sin_cos_f64(self)
    }
}

impl Real for f32 {
    #[inline(always)]
    fn of(x: f64) -> Self {
        x as f32
    }
    #[inline(always)]
    fn as_f64(self) -> f64 {
        f64::from(self)
    }
    #[inline(always)]
    fn sin_cos_fast(self) -> (Self, Self) {
        let (s, c) = sin_cos_f64(f64::from(self));
        (s as f32, c as f32)
    }
}
