//! shoal-fish: the complete on-board program of one robotic fish (thesis
//! section 2.1), the same code on a real board, in the virtual robot
//! (`shoal robot`) and in every fish of the simulated tank.
//!
//! [`FishController`] takes the link's bytes in and gives the servo angles
//! out, one call per control tick: the linear CPG of eqs. (3.5)-(3.8)
//! (`shoal-cpg`, exact stepper) behind the transition layer of section
//! 3.1.4 (SET_GAIT: speed by frequency, direction by offset), SET_CPG, the
//! formation coupling of eq. (4.9) from the neighbours' PHASE frames
//! (`shoal-formation`'s on-board law), PHASE broadcasts and FEEDBACK at
//! their rates, heartbeats, time sync and the safe state on link loss
//! (`shoal-link`'s codec and session rules).
//!
//! Without the `std` feature the crate is `#![no_std]`, allocates nothing,
//! formats no float and computes only in its float type `T` (`f32` on a
//! microcontroller, `f64` in the simulator). The C ABI is the separate crate
//! `shoal-fish-ffi` (`crates/fish/ffi`, a `staticlib` with a cbindgen
//! header). With `std`: [`serve`] runs a controller on a serial port in real
//! time, and [`simulate`] runs a host and fish on the simulated radio.
//!
//! ```
//! use shoal_fish::{FishConfig, FishController, Mode, SpeedTable};
//! use shoal_link::{MAX_WIRE, Message, Packet, SetGait};
//! // Fish 1 hears SET_GAIT 2.5 Hz from the host, then swims: its servo
//! // angles oscillate.
//! let mut fish = FishController::<f64>::new(FishConfig::new(1), SpeedTable::thesis())?;
//! let mut rx = [0u8; MAX_WIRE];
//! let n = Packet::new(0, 0, 1, Message::SetGait(SetGait::new(2.5, 0.0)?)).encode(&mut rx)?;
//! let mut tx = [0u8; 256];
//! let mut peak = 0.0f64;
//! for k in 0..100u64 {
//!     let bytes = if k == 0 { &rx[..n] } else { &[][..] };
//!     let tick = fish.tick(k * 20_000, bytes, &mut tx);
//!     peak = peak.max(tick.angles[2].abs());
//! }
//! assert_eq!(fish.status().mode, Mode::Swim);
//! assert!(peak > 0.1, "{peak}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

mod config;
mod controller;
mod error;
mod link;
mod neighbours;

#[cfg(feature = "std")]
pub mod serve;
#[cfg(feature = "std")]
pub mod simulate;

pub use config::{Estimator, FishConfig, SafeAction};
pub use controller::{FishController, MAX_HEADING_GAIN, MAX_STEPS_PER_TICK, Status, Tick};
pub use error::{FishError, Result};
pub use link::{LinkStats, OUTBOX};
pub use shoal_cpg::{Real, SpeedTable};
pub use shoal_formation::LawFloat;
pub use shoal_link::Mode;

/// The float types the controller runs in: a CPG float ([`shoal_cpg::Real`])
/// that the formation law also takes ([`shoal_formation::LawFloat`]); `f32`
/// and `f64`.
pub trait FishFloat: Real + LawFloat {}
impl<T: Real + LawFloat> FishFloat for T {}

/// The constant `x` in `T` (rounded to nearest for `f32`).
#[inline(always)]
pub(crate) fn k<T: Real>(x: f64) -> T {
    <T as Real>::of(x)
}

/// Zero in `T`.
#[inline(always)]
pub(crate) fn zero<T: Real>() -> T {
    <T as num_traits::Zero>::zero()
}
