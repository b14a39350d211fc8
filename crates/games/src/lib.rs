//! shoal-games: evolutionary games of robotic fish (thesis chapters 5 and 6).
//!
//! Chapter 5 (cooperation in robot water polo) and chapter 6 (personalities
//! and leadership in obstacle removal). Game definitions and the per-agent
//! rules build without `std`; solvers and sweeps need the `std` feature.
//!
//! The main types are re-exported here: the modified snowdrift game
//! ([`Snowdrift`], eq. 5.1), bimatrix games and their equilibria
//! ([`Bimatrix`], [`nash::equilibria`]), reactive strategies ([`Reactive`],
//! section 5.3), replicator dynamics ([`Replicator`], eq. 5.7), the Fermi
//! process ([`FermiParams`], eq. 5.11), and the obstacle-removal game
//! ([`ObstacleTask`], eq. 6.1; [`Evolution`], section 6.2) with its Monte
//! Carlo engine ([`obstacle::montecarlo::run_unit`], seeded per (point,
//! run)).
//!
//! ```
//! use shoal_games::{Evolution, Snowdrift};
//! // The snowdrift game of section 5.2 with b = 1, c = 0.5, k = 0.7 and
//! // the closed form of its three Nash equilibria.
//! let g = Snowdrift::new(1.0, 0.5, 0.7)?;
//! assert_eq!(g.nash_closed_form().len(), 3);
//! // Five fish, lambda = 0.5, threshold 2, 100 tasks (section 6.2.2): one
//! // seeded run; the same seed gives the same summary.
//! let e = Evolution::new(5, 0.5, 2.0, 100)?;
//! let a = shoal_games::obstacle::montecarlo::run_unit(&e, 1, 0, 0);
//! let b = shoal_games::obstacle::montecarlo::run_unit(&e, 1, 0, 0);
//! assert_eq!(a.n_c, b.n_c);
//! assert!(a.success_rate >= 0.0 && a.success_rate <= 1.0);
//! # Ok::<(), shoal_games::GamesError>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod error;
pub mod limits;
pub use error::GamesError;

// Chapter 5 modules (snowdrift game, equilibria, reactive strategies,
// replicator dynamics, Fermi process) are declared below this line.
#[cfg(feature = "alloc")]
pub mod bimatrix;
#[cfg(feature = "std")]
pub mod correlated;
pub mod fermi;
#[cfg(feature = "std")]
pub mod nash;
#[cfg(feature = "alloc")]
pub mod reactive;
#[cfg(feature = "std")]
pub mod replicator;
#[cfg(feature = "alloc")]
pub mod snowdrift;

// Chapter 6 modules (the obstacle-removal game and its Monte Carlo engine)
// are declared below this line.
pub mod obstacle;

#[cfg(feature = "alloc")]
pub use bimatrix::{Bimatrix, Matrix};
pub use fermi::{FermiParams, RunLength};
#[cfg(feature = "alloc")]
pub use obstacle::evolution::{Evolution, RunSummary, ThresholdSchedule};
pub use obstacle::{ObstacleFish, ObstacleTask, Role, UpdateRate};
#[cfg(feature = "alloc")]
pub use reactive::{Reactive, StageGame};
#[cfg(feature = "std")]
pub use replicator::Replicator;
#[cfg(feature = "alloc")]
pub use snowdrift::Snowdrift;
