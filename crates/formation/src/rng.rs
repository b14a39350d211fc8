//! Seeded random streams (project convention): one `Xoshiro256PlusPlus`
//! per unit of work, seeded from (master seed, point, run) by SplitMix64,
//! so Monte Carlo results do not depend on the thread count.

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// One SplitMix64 output for state `x` ([`shoal_seed::splitmix64`]).
pub use shoal_seed::splitmix64;

/// The stream of run `run` at sweep point `point` under master `seed`
/// ([`shoal_seed::stream_key`]).
pub fn stream(seed: u64, point: u64, run: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(shoal_seed::stream_key(seed, point, run))
}

/// `n` phases uniform in [0, 2 pi) (the initial condition of Fig. 4.4).
pub fn random_phases(rng: &mut Xoshiro256PlusPlus, n: usize) -> Vec<f64> {
    (0..n)
        .map(|_| rng.random::<f64>() * core::f64::consts::TAU)
        .collect()
}

/// Initial phases of run `run` under `seed` (point 0).
pub fn initial_phases(seed: u64, run: u64, n: usize) -> Vec<f64> {
    random_phases(&mut stream(seed, 0, run), n)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        assert_eq!(initial_phases(1, 0, 5), initial_phases(1, 0, 5));
        assert_ne!(initial_phases(1, 0, 5), initial_phases(1, 1, 5));
        assert_ne!(initial_phases(1, 0, 5), initial_phases(2, 0, 5));
        assert!(
            initial_phases(7, 3, 1000)
                .iter()
                .all(|&x| (0.0..core::f64::consts::TAU).contains(&x))
        );
        let m: f64 = initial_phases(9, 0, 100_000).iter().sum::<f64>() / 1e5;
        assert!((m - core::f64::consts::PI).abs() < 0.03, "{m}");
    }
}
