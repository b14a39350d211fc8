//! The float kernels shared by every crate of shoal (`no_std`, no heap):
//! one sine/cosine per float type and one angle wrap, so that the CPGs
//! (ch. 3), the formation laws (ch. 4), the on-board program, the host
//! controller and the simulator compute the same bits from the same inputs.
//!
//! * [`sincos`] / [`sincos_block`]: `f64`, plain multiplies and adds (no
//!   FMA), vectorized by LLVM inside the simulators' dispatched kernels.
//! * [`sincos_f32`]: `f32` arithmetic only (single-precision FPUs), every
//!   finite `f32` within 0.84 ulp.
//! * [`wrap_pi`] and [`wrap_2pi`]: an angle into (-pi, pi] or [0, 2 pi).
//!
//! ```
//! use shoal_math::{sincos, sincos_f32, wrap_pi};
//! let (s, c) = sincos(0.5);
//! assert!((s - 0.5f64.sin()).abs() < 3e-16 && (c - 0.5f64.cos()).abs() < 3e-16);
//! let (s32, _) = sincos_f32(0.5);
//! assert!((s32 - 0.5f32.sin()).abs() <= f32::EPSILON);
//! assert_eq!(wrap_pi(3.0 * std::f64::consts::PI), std::f64::consts::PI);
//! ```
#![no_std]

#[cfg(test)]
extern crate std;

pub mod angle;
pub mod kernel_f32;
pub mod kernel_f64;

pub use angle::{wrap_2pi, wrap_pi};
pub use kernel_f32::{FAST_LIMIT_F32, cos_block_f32, sincos_f32};
pub use kernel_f64::{BLOCK, FAST_LIMIT, sincos, sincos_block};
