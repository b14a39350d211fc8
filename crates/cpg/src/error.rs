//! The one error type of the crate (usable without `std`).

/// Every error of `shoal-cpg`: invalid parameters, commands, tables and
/// optimizer settings. Nothing in the crate panics on user input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CpgError {
    /// A value is NaN or infinite.
    #[error("{what} must be finite (got {value})")]
    NotFinite {
        /// Which parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A value that must be non-negative (amplitudes, gains) is negative.
    #[error("{what} must be non-negative (got {value})")]
    Negative {
        /// Which parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A value that must be strictly positive (time step, gains) is not.
    #[error("{what} must be positive (got {value})")]
    NotPositive {
        /// Which parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
    },
    /// A value lies outside its admissible interval.
    #[error("{what} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// Which parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A value lies outside a left-open interval (min, max]: `min` itself
    /// is rejected (e.g. a time step must be > 0 and <= the duration).
    #[error("{what} = {value} is outside ({min}, {max}]")]
    OutOfRangeLeftOpen {
        /// Which parameter.
        what: &'static str,
        /// The offending value.
        value: f64,
        /// Lower bound (excluded).
        min: f64,
        /// Upper bound (included).
        max: f64,
    },
    /// The state of a simulated CPG became NaN or infinite (std only): the
    /// time step is too large for the model's gains (RK4 is stable only for
    /// dt x gain below ~2.7), which `gains` names with their values.
    #[cfg(feature = "std")]
    #[error(
        "the CPG state became non-finite at t = {t} s: time step dt = {dt} s is too large for {gains} (RK4 is stable only for dt x gain below ~2.7; use a smaller dt or smaller gains)"
    )]
    Diverged {
        /// Time of the first non-finite sample (s).
        t: f64,
        /// The time step (s).
        dt: f64,
        /// The model's gains with their values, e.g. `"a_r = 1000000, a_x = 20, coupling w = 5"`.
        gains: std::string::String,
    },
    /// The CPG needs at least two joints (section 3.1.1: N >= 2). Only for
    /// joint counts chosen at run time (the `dynamic` module,
    /// std); the const-generic types check N >= 2 at compile time.
    #[error("a CPG needs at least 2 joints (got {0})")]
    TooFewJoints(usize),
    /// More joints than the dynamic front supports.
    #[error("at most {max} joints are supported by the dynamic front (got {got})")]
    TooManyJoints {
        /// Requested joint count.
        got: usize,
        /// Supported maximum.
        max: usize,
    },
    /// A list has the wrong number of entries.
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        /// Which list.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A speed table is invalid (not sorted, too few rows...).
    #[error("speed table: {0}")]
    Table(&'static str),
    /// More speed-table rows than the table's capacity (the `ROWS`
    /// parameter of [`SpeedTable`](crate::SpeedTable); 64 by default).
    #[error(
        "speed table: {got} rows do not fit its capacity of {capacity} rows (SpeedTable<T, ROWS> with ROWS = {capacity})"
    )]
    TooManyRows {
        /// Rows given.
        got: usize,
        /// The table's capacity `ROWS`.
        capacity: usize,
    },
    /// A speed table, schedule or other file could not be parsed (std only).
    #[cfg(feature = "std")]
    #[error("{0}")]
    Parse(std::string::String),
    /// An invalid entry of a command schedule (std only): which entry, and why.
    #[cfg(feature = "std")]
    #[error("schedule command {index}: {source}")]
    Schedule {
        /// 1-based index of the entry.
        index: usize,
        /// What is wrong with it.
        source: std::boxed::Box<CpgError>,
    },
    /// Invalid optimizer settings (std only).
    #[cfg(feature = "std")]
    #[error("APSO: {0}")]
    Apso(std::string::String),
}

/// Result type of the crate.
pub type Result<T, E = CpgError> = core::result::Result<T, E>;

/// Checks that `value` is finite.
pub(crate) fn finite<T: crate::Real>(what: &'static str, value: T) -> Result<T> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(CpgError::NotFinite {
            what,
            value: value.as_f64(),
        })
    }
}

/// Checks that `value` is finite and `>= 0`.
pub(crate) fn non_negative<T: crate::Real>(what: &'static str, value: T) -> Result<T> {
    finite(what, value)?;
    if value < T::zero() {
        Err(CpgError::Negative {
            what,
            value: value.as_f64(),
        })
    } else {
        Ok(value)
    }
}

/// Checks that `value` is finite and `> 0`.
pub(crate) fn positive<T: crate::Real>(what: &'static str, value: T) -> Result<T> {
    finite(what, value)?;
    if value > T::zero() {
        Ok(value)
    } else {
        Err(CpgError::NotPositive {
            what,
            value: value.as_f64(),
        })
    }
}
