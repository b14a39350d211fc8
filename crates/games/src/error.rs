//! The one error type of shoal-games (chapters 5 and 6 of the thesis).
//!
//! Every function that takes user input returns [`GamesError`] instead of
//! panicking; NaN, infinities and out-of-range values are typed errors.

/// Errors of shoal-games. Chapter 5 and chapter 6 each add their variants.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum GamesError {
    // ---- Chapter 6 (obstacle removal, section 6.2) ----
    /// Fewer than two fish (the N-player game of section 6.2.1 needs N >= 2).
    #[error("group size N = {0} is invalid: the obstacle game needs N >= 2")]
    TooFewFish(usize),
    /// The threshold T is outside (0, N] (section 6.2.1) or not finite.
    #[error("threshold T = {threshold} is outside (0, N] for N = {n}")]
    InvalidThreshold {
        /// The offending threshold.
        threshold: f64,
        /// The group size.
        n: usize,
    },
    /// The update rate lambda of eq. (6.4) is outside (0, 1) or not finite.
    #[error("update rate lambda = {0} is outside (0, 1)")]
    InvalidUpdateRate(f64),
    /// A personality s_i is outside (0, 1] or not finite (section 6.2.1).
    #[error("personality s = {0} is outside (0, 1]")]
    InvalidPersonality(f64),
    /// A threshold schedule T(task) is malformed (empty, unordered, gaps).
    #[error("malformed threshold schedule: {0}")]
    MalformedSchedule(alloc_string::String),
    /// Any other invalid parameter (non-finite, negative, zero count...).
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        name: &'static str,
        /// Why it is invalid.
        reason: &'static str,
    },
    /// A success-rate table (section 6.3.2) is malformed.
    #[error("malformed success-rate table: {0}")]
    MalformedTable(alloc_string::String),
    /// A size or an amount of work above its limit in [`crate::limits`]
    /// (checked before anything is allocated or run).
    #[error("{name} = {value} is above the limit of {limit} (shoal_games::limits)")]
    TooLarge {
        /// The option or parameter (or product of them).
        name: &'static str,
        /// The requested value (saturated at `u64::MAX`).
        value: u64,
        /// The limit.
        limit: u64,
    },
    /// A parameter whose value breaks its rule (with the value itself).
    #[error("{name} = {value} is invalid: {rule}")]
    OutOfRange {
        /// The parameter's name.
        name: &'static str,
        /// Its value.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// A long computation was cancelled through its cancel flag.
    #[error("cancelled")]
    Cancelled,
    // ---- Chapter 5 ----
    /// A payoff matrix that is not square where a symmetric game needs one
    /// (replicator dynamics, eq. 5.8), or whose rows differ in length.
    #[error("payoff matrix is {rows}x{cols}: {reason}")]
    BadMatrixShape {
        /// Number of rows.
        rows: usize,
        /// Number of columns (of the offending row).
        cols: usize,
        /// What was expected.
        reason: &'static str,
    },
    /// A NaN or infinite entry or parameter (name of the quantity).
    #[error("{0} must be finite")]
    NonFinite(&'static str),
    /// A probability (reactive strategy u, p, q or a mixed strategy entry)
    /// outside [0, 1] (section 5.2.1).
    #[error("probability {name} = {value} is outside [0, 1]")]
    BadProbability {
        /// Which probability.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The snowdrift parameters violate b > c > 0, k > 0 (eq. 5.1).
    #[error("snowdrift game needs b > c > 0 and k > 0 (got b = {b}, c = {c}, k = {k})")]
    BadSnowdrift {
        /// Benefit.
        b: f64,
        /// Cost.
        c: f64,
        /// Cooperation coefficient.
        k: f64,
    },
    /// The stage game's benefit and cost violate b > c > 0 (eq. 5.1; the
    /// stage game takes k separately).
    #[error("the stage game needs b > c > 0 (got b = {b}, c = {c})")]
    BadBenefitCost {
        /// Benefit.
        b: f64,
        /// Cost.
        c: f64,
    },
    /// The bounds of the cooperation coefficient have k_min > k_max, are
    /// not positive, or k(0) lies outside them (eq. 5.16).
    #[error(
        "k bounds are invalid: need 0 < k_min <= k0 <= k_max (got k_min = {k_min}, k0 = {k0}, k_max = {k_max})"
    )]
    BadKBounds {
        /// Lower bound.
        k_min: f64,
        /// Initial value.
        k0: f64,
        /// Upper bound.
        k_max: f64,
    },
    /// A population smaller than two (the Fermi process of section 5.3 needs
    /// two distinct players and partners).
    #[error("population N = {0} is too small: the Fermi process needs N >= 2")]
    PopulationTooSmall(usize),
    /// A strategy specification that cannot be parsed (`ALLC`, `TFT`, `STFT`,
    /// `ALLD` or `u,p,q`).
    #[error("cannot parse strategy: {0}")]
    BadStrategy(alloc_string::String),
    /// A numerical solver (LP of the correlated equilibria) failed.
    #[error("solver failed: {0}")]
    Solver(alloc_string::String),
}

#[cfg(feature = "alloc")]
mod alloc_string {
    pub use alloc::string::String;
}

/// Without `alloc` the messages of string-carrying variants are static.
#[cfg(not(feature = "alloc"))]
mod alloc_string {
    /// A static message (no heap without `alloc`).
    pub type String = &'static str;
}
