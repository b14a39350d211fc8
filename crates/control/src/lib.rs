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
//!
//! ```
//! use shoal_control::{Pose, Scenario, steer_to};
//! // Steering (section 3.1.4): a target on the fish's left gives a
//! // negative direction offset X, which turns it left.
//! let x = steer_to(&Pose { x: 0.0, y: 0.0, heading: 0.0 }, [1.0, 1.0], 1.5, 1.0);
//! assert!(x < 0.0);
//! // A scenario file (the one `shoal control` reads) and its controller.
//! let s = Scenario::from_toml_str(
//!     "[[fish]]\naddress = 1\n[arena]\nlength = 3.0\nwidth = 2.0\n\
//!      [loop]\nrate_hz = 25.0\nbaud = 115200\n\
//!      [controller.goto]\ntimeout = 10.0\n\
//!      [[controller.goto.target]]\nfish = 1\nx = 2.0\ny = 1.0\n",
//!     "goto.toml",
//! )?;
//! assert_eq!(s.controller.name(), "goto");
//! # Ok::<(), shoal_control::ControlError>(())
//! ```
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
