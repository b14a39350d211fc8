//! shoal-sim2d: a rapier2d tank in which simulated robotic fish run the
//! project's controllers (C. Wang's thesis, ch. 2 robot, ch. 3 locomotion,
//! ch. 4 formations, ch. 6 obstacle removal): every fish runs the robot's
//! own on-board program, shoal-fish's `FishController`, on a simulated
//! radio, and the host-side controllers see only the overhead camera and
//! talk to the fish only through a shoal-link session ([`fleet`]).
//!
//! See `docs/sim2d.md` for the model and `docs/sim-calibration.md` for the
//! calibration against the thesis's measurements.
//!
//! ```
//! use shoal_sim2d::{Kind, Quiet, Scenario, run};
//! // One fish swimming straight at 2.5 Hz for 2 s of simulated time.
//! let s = Scenario::single(Kind::Swim, 2.5, 0.0, 2.0);
//! let out = run(&s, &mut Quiet)?;
//! assert!((out.summary.sim_time_s - 2.0).abs() < 1e-9);
//! assert!(out.frames.len() > 10);
//! # Ok::<(), shoal_sim2d::SimError>(())
//! ```
#![deny(missing_docs)]

pub mod agents;
pub mod board;
pub mod camera;
pub mod energy;
pub mod error;
pub mod fleet;
pub mod formation_config;
pub mod formation_energy;
pub mod formation_run;
pub mod gait;
pub mod heading;
pub mod host;
pub mod hydro;
pub mod log;
pub mod measure;
pub mod obstacle_run;
pub mod output;
pub mod params;
pub mod phase_matching;
pub mod render;
pub mod run;
pub mod scenario;
pub mod serve;
pub mod swim_run;
pub mod tune;
pub mod wake;
pub mod world;

pub use board::{BoardParams, Controller, Pilot, RadioParams, SimTable, default_speed_table};
pub use error::SimError;
pub use fleet::{Fleet, LinkSummary};
pub use formation_config::{Estimator, FormationScenario};
pub use gait::{Gait, GaitShape, TravellingWave};
pub use output::{FormationRecord, FormationSummary, RadioSummary};
pub use params::{BodyParams, FishParams, HydroParams, ServoParams, WakeAdvection, WakeParams};
pub use run::{Flow, Monitor, Quiet, RunOutput, Summary, run};
pub use scenario::{Kind, Scenario};
pub use world::{Hold, ObstacleParams, Pose2, TankParams, World};
