//! shoal-games: evolutionary games of robotic fish (thesis chapters 5 and 6).
//!
//! Chapter 5 (cooperation in robot water polo) and chapter 6 (personalities
//! and leadership in obstacle removal). Game definitions and the per-agent
//! rules build without `std`; solvers and sweeps need the `std` feature.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

#[cfg(feature = "alloc")]
extern crate alloc;

pub mod error;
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
