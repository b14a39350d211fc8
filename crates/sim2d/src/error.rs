//! The one error type of `shoal-sim2d`.

use std::fmt;

/// `:line:column`, or nothing when the position is unknown (line 0: the
/// key is missing from the file).
fn position(line: usize, column: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}:{column}")
    }
}

/// Everything that can go wrong in the simulator; user input never panics.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// A parameter is out of range, NaN or infinite.
    #[error("invalid parameter `{name}`: {msg}")]
    Parameter {
        /// The parameter's name (as in the scenario file).
        name: String,
        /// What is wrong with it.
        msg: String,
    },
    /// A scenario file could not be parsed or validated.
    #[error("{file}{}: {msg}", position(*line, *column))]
    Scenario {
        /// The file (or `<string>`).
        file: String,
        /// 1-based line of the offending key or value (0 if unknown).
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        msg: String,
    },
    /// The physics diverged (NaN or absurd velocity), naming the fish and time.
    #[error("simulation diverged: {0}")]
    Diverged(String),
    /// A file could not be read or written.
    #[error("{path}: {msg}")]
    Io {
        /// The path involved.
        path: String,
        /// The underlying error, formatted.
        msg: String,
    },
    /// The CPG or its transition layer (shoal-cpg) rejected a value.
    #[error("cpg: {0}")]
    Cpg(#[from] shoal_cpg::CpgError),
    /// The formation model (shoal-formation) rejected a value.
    #[error("formation: {0}")]
    Formation(#[from] shoal_formation::FormationError),
    /// A fish's on-board program (shoal-fish) rejected its configuration
    /// or a command.
    #[error("fish: {0}")]
    Fish(#[from] shoal_fish::FishError),
    /// The fish at link address `address` (software in the loop) rejected
    /// its configuration.
    #[error("fish {address}: {source}")]
    FishAt {
        /// The fish's link address.
        address: u8,
        /// Why.
        source: shoal_fish::FishError,
    },
    /// The link (shoal-link: codec, session, radio, budget) failed.
    #[error("link: {0}")]
    Link(#[from] shoal_link::Error),
    /// The host controller or its scenario (shoal-control) failed.
    #[error("{0}")]
    Control(#[from] shoal_control::ControlError),
    /// A camera frame could not be encoded as a pose datagram.
    #[error("camera: {0}")]
    Camera(#[from] shoal_control::poses::PoseReject),
    /// The MCAP log could not be written (Foxglove's SDK).
    #[error("MCAP log: {0}")]
    Log(#[from] foxglove::FoxgloveError),
    /// The live view could not start.
    #[error("{0}")]
    Live(#[from] shoal_link::live::LiveError),
    /// APSO gait tuning failed (its settings, or a simulation it ran).
    #[error("apso: {0}")]
    Tune(Box<shoal_cpg::apso::ApsoError<SimError>>),
}

impl SimError {
    /// A parameter error.
    pub fn param(name: &str, msg: impl fmt::Display) -> Self {
        SimError::Parameter {
            name: name.to_string(),
            msg: msg.to_string(),
        }
    }

    /// An I/O error with its path.
    pub fn io(path: impl fmt::Display, err: impl fmt::Display) -> Self {
        SimError::Io {
            path: path.to_string(),
            msg: err.to_string(),
        }
    }
}
