//! `shoal-seed`: how every random stream of shoal is seeded, in one place
//! (CONTRIBUTING.md, "Determinism").
//!
//! Every stochastic computation takes a master seed and splits its work
//! into units (a sweep point and a run); each unit draws from its own
//! xoshiro256++ stream whose seed is a pure function of (master seed,
//! point, run), so results do not depend on the number of threads or on
//! the order in which units finish. The function is SplitMix64 (Steele,
//! Lea and Flood 2014), chained:
//!
//! - [`stream_key`]: the convention, `m(m(m(seed) ^ point) ^ run)` with `m`
//!   = [`splitmix64`]; the key seeds xoshiro256++ with
//!   `Xoshiro256PlusPlus::seed_from_u64(key)` (which expands it with
//!   SplitMix64 again). Used by shoal-formation (Monte Carlo, initial
//!   phases) and shoal-games (the Fermi process, the obstacle game's Monte
//!   Carlo engine).
//! - Three older derivations, kept bit for bit because published figures
//!   and golden outputs depend on them: [`apso_seed_bytes`] (shoal-cpg's
//!   APSO), [`radio_seed_bytes`] (shoal-link's simulated radio) and
//!   [`control_stream_key`] (shoal-control's and shoal-sim2d's streams:
//!   camera noise, role draws, jitter). New code uses [`stream_key`].
//!
//! No dependencies and no `std`: the firmware crates use it too.
//!
//! ```
//! use shoal_seed::{splitmix64, splitmix64_next, stream_key};
//! // SplitMix64's reference outputs for state 0 (Vigna's splitmix64.c).
//! assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
//! let mut s = 0;
//! assert_eq!(splitmix64_next(&mut s), 0xE220_A839_7B1D_CDAF);
//! assert_eq!(splitmix64_next(&mut s), 0x6E78_9E6A_A1B9_65F4);
//! // Units differ by point and by run; the key is a pure function.
//! assert_ne!(stream_key(1, 0, 1), stream_key(1, 1, 0));
//! assert_eq!(stream_key(7, 3, 9), stream_key(7, 3, 9));
//! ```
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]

/// SplitMix64's increment (the golden ratio times 2^64, odd).
pub const GOLDEN_GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output for state `z`: the state advanced by
/// [`GOLDEN_GAMMA`], then mixed (Steele, Lea, Flood 2014; the finaliser is
/// Stafford's variant 13).
#[inline]
pub const fn splitmix64(z: u64) -> u64 {
    let mut z = z.wrapping_add(GOLDEN_GAMMA);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One step of the SplitMix64 generator: returns [`splitmix64`] of the
/// state and advances the state by [`GOLDEN_GAMMA`].
#[inline]
pub fn splitmix64_next(state: &mut u64) -> u64 {
    let out = splitmix64(*state);
    *state = state.wrapping_add(GOLDEN_GAMMA);
    out
}

/// The key of unit (`point`, `run`) under master `seed`, the project's
/// convention: `m(m(m(seed) ^ point) ^ run)` with `m` = [`splitmix64`].
/// Seed xoshiro256++ with it through `seed_from_u64`.
#[inline]
pub const fn stream_key(seed: u64, point: u64, run: u64) -> u64 {
    splitmix64(splitmix64(splitmix64(seed) ^ point) ^ run)
}

/// The 32 seed bytes of APSO's stream (`point`, `run`) under `seed`
/// (shoal-cpg, section 3.2): two chained generator steps mixing in the
/// point and the run, then four outputs of the generator, little-endian.
pub fn apso_seed_bytes(seed: u64, point: u64, run: u64) -> [u8; 32] {
    let mut s = seed;
    let a = splitmix64_next(&mut s);
    let mut s = a ^ point;
    let b = splitmix64_next(&mut s);
    let mut s = b ^ run;
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix64_next(&mut s).to_le_bytes());
    }
    bytes
}

/// The 32 seed bytes of the simulated radio's stream (`a`, `b`) under
/// `seed` (shoal-link): the two indices multiplied by odd constants and
/// mixed in by chained generator steps, then four outputs, little-endian.
pub fn radio_seed_bytes(seed: u64, a: u64, b: u64) -> [u8; 32] {
    let mut s = seed;
    let mut k = splitmix64_next(&mut s) ^ a.wrapping_mul(0xD1B5_4A32_D192_ED03);
    let mut k2 = splitmix64_next(&mut k) ^ b.wrapping_mul(0x8CB9_2BA7_2F3D_8DD7);
    let mut bytes = [0u8; 32];
    for c in bytes.chunks_exact_mut(8) {
        c.copy_from_slice(&splitmix64_next(&mut k2).to_le_bytes());
    }
    bytes
}

/// The key of shoal-control's (and so shoal-sim2d's) stream (`point`,
/// `run`) under `seed`: `m(seed ^ m(point ^ m(run + 0x5EED)))`; seed
/// xoshiro256++ with it through `seed_from_u64`.
#[inline]
pub const fn control_stream_key(seed: u64, point: u64, run: u64) -> u64 {
    splitmix64(seed ^ splitmix64(point ^ splitmix64(run.wrapping_add(0x5EED))))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The derivations as the crates wrote them before they shared this
    /// one (shoal-cpg's stateful step, formation/games' chained key).
    fn old_step(state: &mut u64) -> u64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    #[test]
    fn the_step_is_the_old_stateful_step() {
        let (mut a, mut b) = (12345u64, 12345u64);
        for _ in 0..1000 {
            assert_eq!(splitmix64_next(&mut a), old_step(&mut b));
            assert_eq!(a, b);
        }
    }

    #[test]
    fn apso_bytes_are_the_old_derivation() {
        let mut s = 42u64;
        let a = old_step(&mut s);
        let mut s = a ^ 3;
        let b = old_step(&mut s);
        let mut s = b ^ 5;
        let mut want = [0u8; 32];
        for c in want.chunks_exact_mut(8) {
            c.copy_from_slice(&old_step(&mut s).to_le_bytes());
        }
        assert_eq!(apso_seed_bytes(42, 3, 5), want);
    }

    #[test]
    fn keys_separate_points_and_runs() {
        let mut keys = [0u64; 64];
        for p in 0..8u64 {
            for r in 0..8u64 {
                keys[(p * 8 + r) as usize] = stream_key(1, p, r);
            }
        }
        keys.sort_unstable();
        assert!(keys.windows(2).all(|w| w[0] != w[1]));
        assert_ne!(control_stream_key(1, 0, 0), stream_key(1, 0, 0));
    }
}
