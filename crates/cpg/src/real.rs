//! The float abstraction: everything in the crate is generic over `f32` and
//! `f64` through [`Real`].
//!
//! # One float type end to end
//!
//! A CPG in `f32` computes in `f32` only (issue 11, item 2): the per-tick
//! outputs theta_i = x_i + r_i cos phi_i (eq. 3.4) use [`sin_cos_f32`], an
//! `f32` Cody-Waite reduction and `f32` minimax polynomials, and the exact
//! stepper's coefficients use it too ([`Real::sin_cos_native`]). `exp`,
//! `exp_m1`, `sqrt` and `floor` come from `num_traits::Float`, whose `f32`
//! versions (libm's `expf`, `expm1f`, `sqrtf`, `floorf` on firmware) are
//! `f32`-only. Constants are written as `T::of(c)` with `c` an `f64`
//! literal; that is a conversion of a constant (folded at compile time in an
//! optimized build), not arithmetic. [`Real::as_f64`] appears only on error
//! paths (the values stored in a [`CpgError`](crate::CpgError)).
//!
//! There is no `f64` arithmetic on the `f32` path: [`sin_cos_f32`] reduces
//! arguments beyond [`FAST_LIMIT_F32`] exactly in integers (phases stay far
//! below that anyway with
//! [`CpgState::wrap_phases`](crate::CpgState::wrap_phases)).
//!
//! Both sine/cosine kernels are [`shoal_math`]'s, shared bit for bit with
//! the formation laws, the on-board program and the simulator.

use core::fmt::{Debug, Display};
use num_traits::{Float, FloatConst};

/// A float type the CPGs can run in (`f32` on firmware, `f64` on a PC).
///
/// The math (`exp`, `sin`, `cos`, ...) comes from `num_traits::Float`: the
/// std implementation with the `std` feature, `libm` without it.
pub trait Real: Float + FloatConst + Default + Debug + Display + Send + Sync + 'static {
    /// Converts an `f64` constant (rounding to nearest for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` (exact for both implementations). Used for error
    /// values only, never while stepping.
    fn as_f64(self) -> f64;
    /// (sin x, cos x) for the outputs theta_i (eq. 3.4) and Ijspeert's
    /// coupling (eq. 3.16): [`sin_cos_f64`] for `f64` (absolute error
    /// <= 4e-16), [`sin_cos_f32`] for `f32` (computed in `f32` only,
    /// <= 0.84 ulp, see its documentation).
    fn sin_cos_fast(self) -> (Self, Self);
    /// (sin x, cos x) computed in `Self`'s own precision, for the
    /// coefficients of the exact stepper (the N = 2 propagator of eq. 3.3).
    ///
    /// `f64`: `num_traits::Float::sin_cos` (std or libm, as before this
    /// method existed, so `f64` results are unchanged). `f32`:
    /// [`sin_cos_f32`], because libm's `sinf`/`cosf` evaluate in `f64`.
    fn sin_cos_native(self) -> (Self, Self) {
        Float::sin_cos(self)
    }
    /// cos x_i of every element, bit-identical to
    /// `x.map(|v| v.sin_cos_fast().1)`, for the outputs theta_i of eq. (3.4).
    ///
    /// `f64`: [`shoal_math::sincos_block`], whose branch-free loop LLVM
    /// vectorizes (same bits as [`sin_cos_f64`] element by element, test
    /// `block_equals_scalar_bitwise` in shoal-math). `f32`: element by
    /// element with [`sin_cos_f32`].
    #[inline(always)]
    fn cos_array<const N: usize>(x: &[Self; N]) -> [Self; N] {
        x.map(|v| v.sin_cos_fast().1)
    }
}

/// Largest |x| of [`sin_cos_f32`]'s Cody-Waite path.
pub use shoal_math::FAST_LIMIT_F32;
/// sin and cos of an `f64`: [`shoal_math::sincos`] (Cody-Waite reduction
/// and fdlibm's minimax polynomials, absolute error
/// <= 4e-16 for |x| <= 1.5e6, `libm` beyond), the same function as the
/// formation simulators' and the on-board laws' `f64` path, bit for bit.
pub use shoal_math::sincos as sin_cos_f64;
/// sin and cos of an `f32`, computed in `f32` (and integer) arithmetic only:
/// [`shoal_math::sincos_f32`] (Cody-Waite reduction below
/// [`FAST_LIMIT_F32`], exact integer reduction beyond, `f32` minimax
/// polynomials, no FMA, so the same bits on every target; every finite
/// `f32` within 0.84 ulp and 5e-8 absolute). Shared with the formation
/// laws' `f32` path and the on-board program.
pub use shoal_math::sincos_f32 as sin_cos_f32;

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
    #[inline(always)]
    fn cos_array<const N: usize>(x: &[Self; N]) -> [Self; N] {
        let mut s = [0.0; N];
        let mut c = [0.0; N];
        shoal_math::sincos_block(x, &mut s, &mut c);
        c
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
        sin_cos_f32(self)
    }
    #[inline(always)]
    fn sin_cos_native(self) -> (Self, Self) {
        sin_cos_f32(self)
    }
    /// [`cos_array_f32`]: lane-wise, vectorized, the bits of
    /// [`sin_cos_f32`].
    #[inline(always)]
    fn cos_array<const N: usize>(x: &[Self; N]) -> [Self; N] {
        cos_array_f32(x)
    }
}

/// cos x_i of every element, bit-identical to `sin_cos_f32(x_i).1`
/// ([`shoal_math::cos_block_f32`]: vectorized where the Cody-Waite path
/// applies).
#[inline(always)]
pub fn cos_array_f32<const N: usize>(x: &[f32; N]) -> [f32; N] {
    shoal_math::cos_block_f32(x)
}
