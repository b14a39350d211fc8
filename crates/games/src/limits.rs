//! Size and work limits of shoal-games. A request above a limit is a
//! [`GamesError::TooLarge`] checked before anything is allocated or run:
//! an allocation failure would abort the process (Rust's `Vec` does not
//! report it as an error) and an unbounded request would run without end.
//!
//! The limits are far above the thesis's settings (N <= 30 fish, 10^4
//! tasks, 100 runs, 1080 sweep points, 10^4 Fermi runs, 10^7 games per
//! Fermi run) and low enough that what they admit fits a 24 GiB machine
//! and finishes in hours, not years, on one machine.

use crate::GamesError;

/// Largest obstacle group N (the integer initiator sampler needs the sum
/// of the weights `round(s 2^52)` below 2^64).
pub const MAX_FISH: usize = 4095;

/// Largest number of tasks of one obstacle evolution (10^9: about ten
/// seconds per run for N = 10 on one core).
pub const MAX_TASKS: u64 = 1_000_000_000;

/// Largest number of independent runs per point of an obstacle run or
/// sweep (2^24).
pub const MAX_RUNS: u64 = 1 << 24;

/// Largest number of points of an obstacle sweep (2^20).
pub const MAX_POINTS: usize = 1 << 20;

/// Largest number of (point, run) units of one obstacle sweep (2^24): the
/// sweep holds one 40-byte summary per unit (640 MiB at the limit).
pub const MAX_UNITS: u64 = 1 << 24;

/// Largest total work of one obstacle sweep: tasks summed over every
/// (point, run) unit (10^12, a thousand times the thesis's 1.08e9).
pub const MAX_TOTAL_TASKS: u64 = 1_000_000_000_000;

/// Largest full record of one evolution: tasks x N values (2^26; the
/// personalities are then 512 MiB of `f64` and a CSV of it a few GiB).
pub const MAX_TRACE_VALUES: u64 = 1 << 26;

/// Largest worker-thread count of a sweep (`threads`, `--threads`).
pub const MAX_THREADS: usize = 1024;

/// Largest population of the Fermi process (2^20: one byte per player per
/// worker thread).
pub const MAX_POPULATION: usize = 1 << 20;

/// Largest number of stage games of one Fermi run (`max_games`,
/// `fixed_games`): 10^9, about ten seconds on one core.
pub const MAX_GAMES: u64 = 1_000_000_000;

/// Largest number of Fermi runs per eta (2^40; runs are reduced in blocks,
/// so memory does not grow with it).
pub const MAX_FERMI_RUNS: u64 = 1 << 40;

/// Largest total work of a Fermi sweep with a fixed run length: etas x
/// runs x `fixed_games` (10^12 stage games).
pub const MAX_TOTAL_GAMES: u64 = 1_000_000_000_000;

/// `value` of `name` at most `limit`, else [`GamesError::TooLarge`].
pub fn check(name: &'static str, value: u64, limit: u64) -> Result<(), GamesError> {
    if value > limit {
        return Err(GamesError::TooLarge { name, value, limit });
    }
    Ok(())
}

/// `a * b` saturated at `u64::MAX` (for products checked against a limit).
pub fn product(a: u64, b: u64) -> u64 {
    a.saturating_mul(b)
}

/// A count that must be at least 1 (`name` = 0 is
/// [`GamesError::OutOfRange`]).
pub fn check_positive(name: &'static str, value: u64) -> Result<(), GamesError> {
    if value == 0 {
        return Err(GamesError::OutOfRange {
            name,
            value: 0.0,
            rule: "must be at least 1",
        });
    }
    Ok(())
}

/// N fish: `2 <= n <= MAX_FISH`.
pub fn check_fish(n: usize) -> Result<(), GamesError> {
    check("fish (N)", n as u64, MAX_FISH as u64)
}

/// A worker-thread count: None (all cores) or `1..=MAX_THREADS`.
pub fn check_threads(threads: Option<usize>) -> Result<(), GamesError> {
    match threads {
        None => Ok(()),
        Some(0) => Err(GamesError::OutOfRange {
            name: "threads",
            value: 0.0,
            rule: "must be at least 1",
        }),
        Some(t) => check("threads", t as u64, MAX_THREADS as u64),
    }
}

/// The full record (trace) of `tasks` tasks of `n` fish.
pub fn check_trace(n: usize, tasks: u64) -> Result<(), GamesError> {
    check(
        "tasks x fish (full per-task record)",
        product(tasks, n as u64),
        MAX_TRACE_VALUES,
    )
}

/// Largest benefit b, cost c and cooperation coefficient k of the
/// snowdrift game (eq. 5.1; the thesis's are 1.5, 1 and 0.01-2.5): the
/// payoffs, products such as k c and the welfare (eq. 5.5) stay finite.
pub const MAX_PAYOFF: f64 = 1e100;

/// `value` of parameter `name`, or [`GamesError::OutOfRange`] above
/// [`MAX_PAYOFF`] in magnitude.
pub fn check_payoff(name: &'static str, value: f64) -> Result<(), GamesError> {
    if value.abs() > MAX_PAYOFF {
        return Err(GamesError::OutOfRange {
            name,
            value,
            rule: "must be at most 1e100 in magnitude (shoal_games::limits::MAX_PAYOFF)",
        });
    }
    Ok(())
}
