//! The one error type of the crate (usable without `std`).

/// Errors of shoal-formation: every invalid input is reported, never panics.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FormationError {
    /// A formation or graph with no fish / no vertex.
    #[error("empty formation or graph")]
    Empty,
    /// Two fish on the same lattice position (column, lateral half-step).
    #[error("two fish at column {column}, lateral position {lateral}")]
    DuplicatePosition {
        /// Column (front = 0).
        column: usize,
        /// Lateral position in half-steps.
        lateral: i64,
    },
    /// A fish that is off the diamond lattice (lateral parity of its column
    /// does not alternate with the column ahead), or a diamond whose columns
    /// cannot be centred on the lattice.
    #[error("not on the diamond lattice: {0}")]
    OffLattice(&'static str),
    /// A vertex index out of range (0-based internally).
    #[error("vertex {index} out of range for a graph of {n} vertices")]
    VertexOutOfRange {
        /// The offending index.
        index: usize,
        /// Number of vertices.
        n: usize,
    },
    /// A self-loop (i in N_i) in a neighbour graph.
    #[error("self-loop at vertex {0}")]
    SelfLoop(usize),
    /// A parameter that is NaN, infinite or out of its range.
    #[error("invalid parameter {name}: {reason}")]
    Parameter {
        /// Parameter name.
        name: &'static str,
        /// What is wrong.
        reason: &'static str,
    },
    /// A phase (initial condition or received value) that is NaN or infinite.
    #[error("phase {index} is not finite")]
    NonFinitePhase {
        /// Index of the phase (0-based).
        index: usize,
    },
    /// Vector or matrix sizes that do not match the graph.
    #[error("size mismatch: expected {expected}, got {got}")]
    SizeMismatch {
        /// Expected size.
        expected: usize,
        /// Given size.
        got: usize,
    },
    /// The set E* of eq. (4.8) is empty: no consistent two-colouring.
    #[error("the antiphase set E* is empty (the neighbour graph is not two-colourable)")]
    NoAntiphaseState,
    /// An adaptive integration that could not meet its tolerance.
    #[error("adaptive step size underflow at t = {t}")]
    StepSizeUnderflow {
        /// Time reached.
        t: f64,
    },
    /// A graph too large for a dense computation.
    #[error("{what}: {n} exceeds the limit of {limit}")]
    TooLarge {
        /// What was requested.
        what: &'static str,
        /// The size requested.
        n: usize,
        /// The limit.
        limit: usize,
    },
    /// The lower-level CPG (shoal-cpg) rejected its parameters (eq. 4.9).
    #[cfg(feature = "std")]
    #[error("CPG: {0}")]
    Cpg(#[from] shoal_cpg::CpgError),
}

/// Result alias of the crate.
pub type Result<T> = core::result::Result<T, FormationError>;

/// Checks that `x` is finite, else a [`FormationError::Parameter`].
pub(crate) fn finite(name: &'static str, x: f64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(FormationError::Parameter {
            name,
            reason: "must be finite",
        })
    }
}

/// Checks that `x` is finite and > 0.
pub(crate) fn positive(name: &'static str, x: f64) -> Result<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(FormationError::Parameter {
            name,
            reason: "must be finite and > 0",
        })
    }
}
