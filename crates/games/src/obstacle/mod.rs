//! Chapter 6: personalities and leadership in obstacle removal.
//!
//! * [`task`] — the N-player snowdrift stage game, eqs. (6.1)-(6.3);
//! * [`agent`] — one fish's decision logic (decision time, follow or
//!   free-ride, eq. 6.4), `no_std` and heap-free, for robots and simulator;
//! * [`evolution`] — one evolution of many tasks, fast exact sampler,
//!   streaming summaries and full traces (needs `alloc`);
//! * [`montecarlo`], [`stats`], [`fit`], [`experiments`] — the parallel
//!   Monte Carlo engine over (point, run) units, confidence intervals, the
//!   least-squares fit of T (section 6.3.2) and the thesis's presets (`std`).

pub mod agent;
pub mod task;

#[cfg(feature = "alloc")]
pub mod evolution;

#[cfg(feature = "std")]
pub mod experiments;
#[cfg(feature = "std")]
pub mod fit;
#[cfg(feature = "std")]
pub mod montecarlo;
#[cfg(feature = "std")]
pub mod stats;

pub use agent::{ObstacleFish, Role, UpdateRate};
pub use task::{ObstacleTask, success_probability};
