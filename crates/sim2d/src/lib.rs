//! shoal-sim2d: a rapier2d tank in which simulated robotic fish run the
//! project's controllers (C. Wang's thesis, ch. 2 robot, ch. 3 locomotion,
//! ch. 4 formations, ch. 6 obstacle removal).
//!
//! See `docs/sim2d.md` for the model and `docs/sim-calibration.md` for the
//! calibration against the thesis's measurements.
#![deny(missing_docs)]

pub mod camera;
pub mod cpg_gait;
pub mod error;
pub mod formation_run;
pub mod gait;
pub mod hydro;
pub mod log;
pub mod measure;
pub mod params;
pub mod render;
pub mod run;
pub mod scenario;
pub mod tune;
pub mod world;

pub use cpg_gait::CpgGait;
pub use error::SimError;
pub use formation_run::{FormationScenario, FormationSummary};
pub use gait::{Gait, GaitShape, TravellingWave};
pub use params::{BodyParams, FishParams, HydroParams, ServoParams};
pub use run::{Monitor, Quiet, RunOutput, Summary, run};
pub use scenario::{Kind, Scenario};
pub use world::{ObstacleParams, Pose2, TankParams, World};
