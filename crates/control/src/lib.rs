//! shoal-control: the host's real-time controller (thesis sections 2.2,
//! 3.3, 4.3, 6.3). Behaviours see only camera observations and link
//! telemetry and emit commands to fish addresses ([`Controller`]); the same
//! controllers run against the simulated tank and against real robots.
//!
//! The behaviours: [`GoTo`] (go to a point and hold a heading),
//! [`Sequence`] (Fig. 3.5), [`Circle`] (Fig. 3.7b), [`FormationSwim`]
//! (section 4.3) and [`ObstacleTask`] (chapter 6), all built on the heading
//! controller of [`steer`]. [`Scenario`] reads one experiment from a TOML
//! file. See `docs/control.md`.
#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod circle;
pub mod error;
pub mod formation;
pub mod goto;
pub mod log;
pub mod obstacle;
pub mod poses;
pub mod radio;
pub mod random;
pub mod rt;
pub mod scenario;
pub mod sequence;
pub mod stats;
pub mod steer;
mod timed;
pub mod trails;
pub mod types;

pub use circle::{Circle, CircleMode, CircleParams, ClosedCircle, OpenCircle, Turn};
pub use error::ControlError;
pub use formation::{FormationParams, FormationSwim, PhaseLink};
pub use goto::{GoTo, GoToLaw, GoToParams, GoToPhase, GoToTarget};
pub use obstacle::{
    FishOutcome, ObstacleMember, ObstacleParams, ObstacleTask, TaskRole, TaskState, TaskSummary,
};
pub use scenario::{
    Arena, BuiltController, ControllerSpec, FishPort, FishSpec, LoopSpec, PosesSpec, RadioSpec,
    Scenario, StartPose,
};
pub use sequence::{Sequence, SequenceParams, SequenceStep};
pub use steer::{PoseAverager, steer_to};
pub use types::{
    Addressed, Command, Controller, Event, FishLink, Frame, Observation, Pose, Progress, Telemetry,
};
