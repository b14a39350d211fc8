//! The Fermi process with a co-evolving cooperation coefficient k
//! (section 5.3, eqs. 5.15-5.17).
//!
//! Per-agent rules ([`fermi_probability`], [`k_update`]) need no heap and
//! build without `std`; one run of the process ([`run_once`]) needs `alloc`;
//! the parallel sweep of Fig. 5.3 ([`fermi_sweep`]) needs `std` (rayon).
//!
//! One stage game `g`: pick `P_a != P_b` uniformly; `P_a` plays the stage
//! game (5.7) against `P_c`, uniform among the other `N - 1` players, and
//! `P_b` against `P_d`, uniform among the players other than `P_b`; the
//! payoffs `E_a`, `E_b` use the current `k(g)`; `n_cc(g)` is the number of
//! mutual-cooperation rounds of both games (exact expectation per pairing,
//! an integer for deterministic strategies); `P_a` adopts `P_b`'s strategy
//! with the Fermi probability (5.15); then `k` is updated by (5.16)-(5.17).
//!
//! Run length (the thesis does not say, errata item 5): by default a run
//! lasts until the population is monomorphic (absorbed), with a cap on the
//! number of stage games. After absorption the strategies never change and
//! `k` moves by the constant step `1 - eta n_cc / (2m)` every game, so its
//! limit (k_min, k_max, or its current value if the step is exactly zero)
//! is taken directly; this is the same as running until k stops changing.
//! [`RunLength::Fixed`] runs a fixed number of games instead.

#[cfg(feature = "alloc")]
use alloc::vec;
#[cfg(feature = "alloc")]
use alloc::vec::Vec;

use num_traits::Float;
#[cfg(feature = "alloc")]
use rand_xoshiro::rand_core::Rng;

use crate::GamesError;
#[cfg(feature = "alloc")]
use crate::reactive::StageGame;

/// The imitation probability of eq. (5.15):
/// `p = 1 / (1 + exp(-beta (E_b - E_a)))`.
#[inline]
pub fn fermi_probability(beta: f64, e_a: f64, e_b: f64) -> f64 {
    1.0 / (1.0 + Float::exp(-beta * (e_b - e_a)))
}

/// One agent's imitation decision (eq. 5.15) given a uniform draw `u` in
/// [0, 1): `P_a` adopts `P_b`'s strategy iff `u < p`. Heap-free, for firmware.
#[inline]
pub fn imitates(beta: f64, e_a: f64, e_b: f64, u: f64) -> bool {
    u < fermi_probability(beta, e_a, e_b)
}

/// The k update of eqs. (5.16)-(5.17):
/// `k~ = k + (1 - eta n_cc / (2m))`, clamped to `[k_min, k_max]`.
#[inline]
pub fn k_update(k: f64, n_cc: f64, eta: f64, m: u32, k_min: f64, k_max: f64) -> f64 {
    clamp_k(k + k_step(n_cc, eta, m), k_min, k_max)
}

/// The increment `1 - eta n_cc / (2m)` of eq. (5.17).
#[inline]
pub fn k_step(n_cc: f64, eta: f64, m: u32) -> f64 {
    1.0 - eta * n_cc / (2.0 * m as f64)
}

#[inline]
fn clamp_k(kt: f64, k_min: f64, k_max: f64) -> f64 {
    if kt > k_max {
        k_max
    } else if kt < k_min {
        k_min
    } else {
        kt
    }
}

/// SplitMix64's output function ([`shoal_seed::splitmix64`]).
pub use shoal_seed::splitmix64;

/// The seed of the random stream of run `run` at sweep point `point`,
/// derived from the master `seed` by chained SplitMix64, so results do not
/// depend on thread count or scheduling ([`shoal_seed::stream_key`]).
#[inline]
pub fn stream_seed(seed: u64, point: u64, run: u64) -> u64 {
    shoal_seed::stream_key(seed, point, run)
}

/// How long one run lasts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunLength {
    /// Until the population is monomorphic, at most `max_games` stage games;
    /// then k is taken to its limit (see the module documentation).
    UntilAbsorbed {
        /// Cap on the number of stage games.
        max_games: u64,
    },
    /// Exactly `games` stage games.
    Fixed {
        /// Number of stage games.
        games: u64,
    },
}

/// Parameters of the Fermi process (section 5.3.2).
#[derive(Debug, Clone, PartialEq)]
pub struct FermiParams {
    /// Population size N (>= 2).
    pub population: usize,
    /// Imitation intensity beta (>= 0).
    pub beta: f64,
    /// Learning coefficient eta (> 0).
    pub eta: f64,
    /// Initial cooperation coefficient k(0).
    pub k0: f64,
    /// Lower bound k_min (> 0).
    pub k_min: f64,
    /// Upper bound k_max.
    pub k_max: f64,
    /// Run length.
    pub run_length: RunLength,
}

impl FermiParams {
    /// The thesis's setting: N = 12, beta = 2, k(0) = 0.5, k in [0.1, 1.5],
    /// runs until absorption (cap 10^7 games).
    pub fn thesis(eta: f64) -> Self {
        FermiParams {
            population: 12,
            beta: 2.0,
            eta,
            k0: 0.5,
            k_min: 0.1,
            k_max: 1.5,
            run_length: RunLength::UntilAbsorbed {
                max_games: 10_000_000,
            },
        }
    }

    /// Checks every parameter.
    pub fn validate(&self) -> Result<(), GamesError> {
        if self.population < 2 {
            return Err(GamesError::PopulationTooSmall(self.population));
        }
        crate::limits::check(
            "population",
            self.population as u64,
            crate::limits::MAX_POPULATION as u64,
        )?;
        let (name, games) = match self.run_length {
            RunLength::UntilAbsorbed { max_games } => ("max_games", max_games),
            RunLength::Fixed { games } => ("fixed_games", games),
        };
        crate::limits::check_positive(name, games)?;
        crate::limits::check(name, games, crate::limits::MAX_GAMES)?;
        for (name, v) in [
            ("beta", self.beta),
            ("eta", self.eta),
            ("k0", self.k0),
            ("k_min", self.k_min),
            ("k_max", self.k_max),
        ] {
            if !v.is_finite() {
                return Err(GamesError::NonFinite(name));
            }
        }
        if self.beta < 0.0 {
            return Err(GamesError::InvalidParameter {
                name: "beta",
                reason: "imitation intensity must be >= 0",
            });
        }
        if self.eta <= 0.0 {
            return Err(GamesError::InvalidParameter {
                name: "eta",
                reason: "learning coefficient must be > 0",
            });
        }
        if !(self.k_min > 0.0 && self.k_min <= self.k0 && self.k0 <= self.k_max) {
            return Err(GamesError::BadKBounds {
                k_min: self.k_min,
                k0: self.k0,
                k_max: self.k_max,
            });
        }
        Ok(())
    }
}

/// The outcome of one run.
#[cfg(feature = "alloc")]
#[derive(Debug, Clone, PartialEq)]
pub struct RunOutcome {
    /// Final number of players of each strategy.
    pub counts: Vec<u32>,
    /// Final k (its limit after absorption).
    pub k: f64,
    /// Stage games played.
    pub games: u64,
    /// Whether the population ended monomorphic.
    pub absorbed: bool,
}

/// Equal initial shares: `N / n` players per strategy, the remainder going
/// to the first strategies.
#[cfg(feature = "alloc")]
pub fn equal_counts(population: usize, n_strategies: usize) -> Vec<u32> {
    let base = population / n_strategies;
    let rem = population % n_strategies;
    (0..n_strategies)
        .map(|i| (base + usize::from(i < rem)) as u32)
        .collect()
}

/// Uniform index in `0..n` from 32 random bits (multiply-shift; bias below
/// `n / 2^32`).
#[cfg(feature = "alloc")]
#[inline]
fn below(bits: u64, n: u64) -> u64 {
    ((bits & 0xFFFF_FFFF) * n) >> 32
}

/// Runs the Fermi process once from the initial `counts` with the random
/// stream `rng` (section 5.3.1).
#[cfg(feature = "alloc")]
pub fn run_once<R: Rng>(
    game: &StageGame,
    params: &FermiParams,
    counts: &[u32],
    rng: &mut R,
) -> Result<RunOutcome, GamesError> {
    run_engine(game, params, counts, rng)
}

/// [`run_once`] on a stream taken by value: the same draws and the same
/// result, faster (the generator's state stays in registers, since no
/// caller can see it between two draws).
#[cfg(feature = "alloc")]
pub fn run_once_owned<R: Rng>(
    game: &StageGame,
    params: &FermiParams,
    counts: &[u32],
    rng: R,
) -> Result<RunOutcome, GamesError> {
    // A fresh local (not the argument's memory), so that it lives in
    // registers.
    let mut local = rng;
    run_engine(game, params, counts, &mut local)
}

/// The engine of [`run_once`]. Branch-free where the branches are random:
/// whether P_a and P_b differ and whether P_a imitates only select values
/// (the imitation draw is taken, and the generator advanced, only when they
/// differ, exactly as in the sequential reading); the only remaining
/// branch in the loop that is not almost always taken the same way is the
/// cache miss of the Fermi probability.
#[cfg(feature = "alloc")]
#[inline(always)]
fn run_engine<R: Rng>(
    game: &StageGame,
    params: &FermiParams,
    counts: &[u32],
    rng: &mut R,
) -> Result<RunOutcome, GamesError> {
    params.validate()?;
    let ns = game.strategies().len();
    if counts.len() != ns || counts.iter().map(|&c| c as usize).sum::<usize>() != params.population
    {
        return Err(GamesError::InvalidParameter {
            name: "initial counts",
            reason: "need one count per strategy, summing to N",
        });
    }
    let a0 = game.base().data();
    let ncc = game.ncc().data();
    let c = game.c();
    let m = game.m();
    let n = params.population as u64;
    let (beta, eta, k_min, k_max) = (params.beta, params.eta, params.k_min, params.k_max);
    // Per pair of pairings (P_a vs P_c, P_b vs P_d): the k step of (5.17),
    // and E_b - E_a = d0 - k dn; when dn = 0 the Fermi probability (5.15)
    // does not depend on k and is tabulated.
    let ns2 = ns * ns;
    let mut step = vec![0.0; ns2 * ns2];
    let mut d0 = vec![0.0; ns2 * ns2];
    let mut dn = vec![0.0; ns2 * ns2];
    let mut pconst = vec![0.0; ns2 * ns2];
    // Cache of the last Fermi probability per pair and the k it was
    // computed at (k sits at a bound most of the time).
    // Entries whose probability does not depend on k (dn = 0) always hit.
    let mut cache_k = vec![f64::NAN; ns2 * ns2];
    let mut cache_p = vec![0.0; ns2 * ns2];
    let mut fixed = vec![false; ns2 * ns2];
    for ia in 0..ns2 {
        for ib in 0..ns2 {
            let t = ia * ns2 + ib;
            step[t] = k_step(ncc[ia] + ncc[ib], eta, m);
            d0[t] = a0[ib] - a0[ia];
            dn[t] = c * (ncc[ib] - ncc[ia]);
            pconst[t] = fermi_probability(beta, 0.0, d0[t]);
            if dn[t] == 0.0 {
                fixed[t] = true;
                cache_p[t] = pconst[t];
            }
        }
    }
    let mut strat: Vec<u8> = Vec::with_capacity(params.population);
    for (s, &cnt) in counts.iter().enumerate() {
        strat.extend(core::iter::repeat_n(s as u8, cnt as usize));
    }
    let mut cnt: Vec<u32> = counts.to_vec();
    let mut k = params.k0;
    let pop = params.population as u32;
    let mut absorbed = cnt.contains(&pop);
    let (cap, stop_on_absorb) = match params.run_length {
        RunLength::UntilAbsorbed { max_games } => (max_games, true),
        RunLength::Fixed { games } => (games, false),
    };
    let mut games = 0u64;
    let last = strat.len() - 1;
    while games < cap {
        if absorbed && stop_on_absorb {
            break;
        }
        let r1 = rng.next_u64();
        let r2 = rng.next_u64();
        // The indices are below N by construction; `min` (a conditional
        // move) only tells the compiler so.
        let a = (below(r1, n) as usize).min(last);
        let mut b = below(r1 >> 32, n - 1) as usize;
        b += usize::from(b >= a);
        let mut pc = below(r2, n - 1) as usize;
        pc += usize::from(pc >= a);
        let mut pd = below(r2 >> 32, n - 1) as usize;
        pd += usize::from(pd >= b);
        let (sa, sb) = (strat[a] as usize, strat[b.min(last)] as usize);
        let ia = sa * ns + strat[pc.min(last)] as usize;
        let ib = sb * ns + strat[pd.min(last)] as usize;
        let t = ia * ns2 + ib;
        let differ = sa != sb;
        if differ && !fixed[t] && cache_k[t] != k {
            cache_k[t] = k;
            cache_p[t] = fermi_probability(beta, 0.0, d0[t] - k * dn[t]);
        }
        let p = cache_p[t];
        // The imitation draw exists only when the strategies differ.
        let u = if differ { rng.next_u64() } else { 0 };
        let u = (u >> 11) as f64 * (1.0 / 9_007_199_254_740_992.0);
        let imitate = differ && u < p;
        strat[a] = if imitate { sb as u8 } else { sa as u8 };
        cnt[sa] -= u32::from(imitate);
        cnt[sb] += u32::from(imitate);
        absorbed = if imitate { cnt[sb] == pop } else { absorbed };
        k = clamp_k(k + step[t], k_min, k_max);
        games += 1;
    }
    if absorbed && stop_on_absorb {
        let s = cnt.iter().position(|&x| x == pop).unwrap_or(0);
        let kt = k_update(k, 2.0 * ncc[s * ns + s], eta, m, k_min, k_max);
        if kt > k {
            k = k_max;
        } else if kt < k {
            k = k_min;
        }
    }
    Ok(RunOutcome {
        counts: cnt,
        k,
        games,
        absorbed,
    })
}

/// Averages over the runs at one value of eta (one point of Fig. 5.3).
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
pub struct FermiPoint {
    /// The learning coefficient.
    pub eta: f64,
    /// Mean final population share of each strategy (Fig. 5.3a).
    pub shares: Vec<f64>,
    /// epsilon_k: fraction of runs whose final k is k_min (Fig. 5.3b).
    pub eps_k: f64,
    /// Fraction of runs whose final k is k_max.
    pub frac_k_max: f64,
    /// Mean final k.
    pub mean_k: f64,
    /// Mean number of stage games per run.
    pub mean_games: f64,
    /// Fraction of runs that ended absorbed.
    pub absorbed: f64,
    /// Total stage games played at this eta.
    pub total_games: u64,
}

/// The sweep of Fig. 5.3: for each eta, `runs` independent runs from equal
/// shares, run `r` at point `i` seeded by [`stream_seed`]`(seed, i, r)`;
/// parallel over all (eta, run) pairs with rayon, reduced in a fixed order,
/// so the result is bit-identical for any thread count. `progress` is called
/// with the number of runs just finished; `cancel` stops the sweep early
/// (returning [`GamesError::Cancelled`]).
#[cfg(feature = "std")]
pub fn fermi_sweep(
    game: &StageGame,
    base: &FermiParams,
    etas: &[f64],
    runs: u64,
    seed: u64,
    progress: Option<&(dyn Fn(u64) + Sync)>,
    cancel: Option<&std::sync::atomic::AtomicBool>,
) -> Result<Vec<FermiPoint>, GamesError> {
    use rayon::prelude::*;
    use std::sync::atomic::Ordering;

    let (params, init) = fermi_setup(game, base, etas, runs)?;
    // Runs are simulated in blocks of CHUNK (in parallel within a block) and
    // reduced in run order, so memory stays bounded for any `runs` and the
    // sums are the same for any thread count.
    const CHUNK: u64 = 1 << 14;
    let mut points = Vec::with_capacity(etas.len());
    for (pt, p) in params.iter().enumerate() {
        let mut tally = FermiTally::new(init.len());
        let mut start = 0u64;
        while start < runs {
            let end = runs.min(start + CHUNK);
            let outcomes: Vec<Option<RunOutcome>> = (start..end)
                .into_par_iter()
                .map(|run| {
                    if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                        return None;
                    }
                    let out = fermi_run(game, p, &init, seed, pt as u64, run).ok();
                    if let Some(pr) = progress {
                        pr(1);
                    }
                    out
                })
                .collect();
            if outcomes.iter().any(Option::is_none) {
                return Err(GamesError::Cancelled);
            }
            for o in outcomes.iter().flatten() {
                tally.push(p, o);
            }
            start = end;
        }
        points.push(tally.point(p));
    }
    Ok(points)
}

/// The checks of [`fermi_sweep`] (parameters, runs, total games, at most
/// 255 strategies) and what its runs share: the parameters at each eta
/// and the initial counts (equal shares).
#[cfg(feature = "std")]
pub fn fermi_setup(
    game: &StageGame,
    base: &FermiParams,
    etas: &[f64],
    runs: u64,
) -> Result<(Vec<FermiParams>, Vec<u32>), GamesError> {
    base.validate()?;
    crate::limits::check_positive("runs", runs)?;
    crate::limits::check("runs", runs, crate::limits::MAX_FERMI_RUNS)?;
    if let RunLength::Fixed { games } = base.run_length {
        crate::limits::check(
            "total stage games (etas x runs x fixed_games)",
            crate::limits::product(crate::limits::product(etas.len() as u64, runs), games),
            crate::limits::MAX_TOTAL_GAMES,
        )?;
    }
    let ns = game.strategies().len();
    if ns > 255 {
        return Err(GamesError::InvalidParameter {
            name: "strategies",
            reason: "at most 255 strategies",
        });
    }
    let mut params = Vec::with_capacity(etas.len());
    for &eta in etas {
        let p = FermiParams {
            eta,
            ..base.clone()
        };
        p.validate()?;
        params.push(p);
    }
    Ok((params, equal_counts(base.population, ns)))
}

/// Run `run` of sweep point `point` under master `seed`: [`run_once`]
/// from `init` with the stream [`stream_seed`]`(seed, point, run)`, so
/// any subset of a sweep's runs (a unit of a distributed sweep) computes
/// exactly the runs of [`fermi_sweep`].
#[cfg(feature = "std")]
pub fn fermi_run(
    game: &StageGame,
    params: &FermiParams,
    init: &[u32],
    seed: u64,
    point: u64,
    run: u64,
) -> Result<RunOutcome, GamesError> {
    use rand_xoshiro::Xoshiro256PlusPlus;
    use rand_xoshiro::rand_core::SeedableRng;
    let rng = Xoshiro256PlusPlus::seed_from_u64(stream_seed(seed, point, run));
    run_once_owned(game, params, init, rng)
}

/// The running totals of one sweep point: runs pushed in run order give
/// [`fermi_sweep`]'s [`FermiPoint`] (integer counts, and k summed in that
/// order).
#[cfg(feature = "std")]
#[derive(Debug, Clone, PartialEq)]
pub struct FermiTally {
    sums: Vec<u64>,
    at_min: u64,
    at_max: u64,
    absorbed: u64,
    games: u64,
    ksum: f64,
    runs: u64,
}

#[cfg(feature = "std")]
impl FermiTally {
    /// No runs yet, for a game of `strategies` strategies.
    pub fn new(strategies: usize) -> Self {
        Self {
            sums: vec![0; strategies],
            at_min: 0,
            at_max: 0,
            absorbed: 0,
            games: 0,
            ksum: 0.0,
            runs: 0,
        }
    }

    /// Adds the next run's outcome (`params`: the point's parameters).
    pub fn push(&mut self, params: &FermiParams, o: &RunOutcome) {
        for (s, &c) in self.sums.iter_mut().zip(&o.counts) {
            *s += u64::from(c);
        }
        self.at_min += u64::from(o.k == params.k_min);
        self.at_max += u64::from(o.k == params.k_max);
        self.absorbed += u64::from(o.absorbed);
        self.games += o.games;
        self.ksum += o.k;
        self.runs += 1;
    }

    /// Runs pushed so far.
    pub fn runs(&self) -> u64 {
        self.runs
    }

    /// The averages over the runs pushed (Fig. 5.3's point at `params.eta`).
    pub fn point(&self, params: &FermiParams) -> FermiPoint {
        let r = self.runs as f64;
        FermiPoint {
            eta: params.eta,
            shares: self
                .sums
                .iter()
                .map(|&s| s as f64 / (r * params.population as f64))
                .collect(),
            eps_k: self.at_min as f64 / r,
            frac_k_max: self.at_max as f64 / r,
            mean_k: self.ksum / r,
            mean_games: self.games as f64 / r,
            absorbed: self.absorbed as f64 / r,
            total_games: self.games,
        }
    }
}

/// The etas of Fig. 5.3: 1.0 to 3.0 in steps of 0.05 (41 values, computed as
/// `1 + i / 20` to avoid accumulated round-off).
pub fn thesis_etas() -> [f64; 41] {
    let mut e = [0.0; 41];
    for (i, v) in e.iter_mut().enumerate() {
        *v = 1.0 + i as f64 / 20.0;
    }
    e
}
