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
    /// An error from a peer crate (CPG, formation, games, link), formatted.
    #[error("{0}")]
    Peer(String),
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
