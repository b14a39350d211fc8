//! # shoal-formation: antiphase synchronization of robotic-fish formations
//!
//! Chapter 4 of C. Wang's thesis (Groningen 2014): fish in an elongated
//! diamond formation save energy when neighbouring body waves are in
//! antiphase. Every fish runs the Kuramoto-type law of eqs. (4.2)-(4.4),
//!
//! ```text
//! theta_i' = omega + gamma * sum_{j in N_i} sin(theta_i - theta_j),
//! ```
//!
//! whose positive sign drives neighbours apart, to a phase difference of pi.
//!
//! Layers (see `docs/formation.md`):
//!
//! * always (`no_std`, heap-free): [`math::sincos`] and [`math::sincos_f32`],
//!   the per-fish coupling law and its integration step ([`onboard`],
//!   generic over `f64` and `f32` through [`LawFloat`]), the shared error
//!   type;
//! * `alloc`: diamond [`formation::Formation`]s and the neighbour rule of
//!   section 4.2.1, directed [`graph::Graph`]s (CSR) with their analyses,
//!   the RK4 and Dormand-Prince simulators ([`dynamics`]), the analyses of
//!   section 4.2.2 ([`analysis`]) and the radio-channel model ([`channel`]);
//! * `std` (default): the Laplacian spectrum (nalgebra), rayon parallelism
//!   (bit-identical to the serial run), the Monte Carlo of Theorem 4.2.5 and
//!   the linearization of Theorem 4.2.4, and the coupled CPGs of eq. (4.9)
//!   ([`cpg`], built on shoal-cpg).
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

#[cfg(feature = "alloc")]
extern crate alloc;

// `error::{finite, positive}` (f64 parameter checks) serve the alloc layer
// only; the on-board law checks its generic floats itself.
#[cfg_attr(not(feature = "alloc"), allow(dead_code))]
pub mod error;
pub mod math;
pub mod onboard;

#[cfg(feature = "alloc")]
pub mod analysis;
#[cfg(feature = "alloc")]
pub mod channel;
#[cfg(feature = "alloc")]
pub mod dynamics;
#[cfg(feature = "alloc")]
pub mod formation;
#[cfg(feature = "alloc")]
pub mod graph;
#[cfg(feature = "alloc")]
pub mod limits;

#[cfg(feature = "std")]
pub mod cpg;
#[cfg(feature = "std")]
pub mod rng;
#[cfg(feature = "std")]
pub mod spectrum;

pub use error::{FormationError, Result};
pub use onboard::{FishPhase, LawFloat, PhaseLaw};

#[cfg(feature = "alloc")]
pub use dynamics::{
    AngleAdditionRk4, Arithmetic, Integrator, Parallelism, PhaseModel, Precision, Rk4, SimOptions,
    Trajectory,
};
#[cfg(feature = "alloc")]
pub use formation::{Formation, Position};
#[cfg(feature = "alloc")]
pub use graph::Graph;
