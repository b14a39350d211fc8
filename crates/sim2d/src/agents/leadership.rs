//! Effective leadership (Couzin et al. 2005, Nature 433:513-516, Fig. 2):
//! a fraction p of a group of N agents is informed, turning toward a
//! preferred direction g with weight omega; the accuracy of the group's
//! direction rises steeply with p and saturates, and the larger the group
//! the smaller the fraction it needs. The agents are [`super::couzin`]'s
//! 2005 rule in free 2-D (or 3-D) space; informed agents stand for the
//! robots (docs/fish-agents.md; the robots themselves lead in the tank,
//! [`super::tank`]).
//!
//! Per run: N agents start in a ball of radius `start_radius` with random
//! headings, round(p N) of them informed with g along +x; after
//! `steps` steps the group's direction is that of the centroid's
//! displacement over the last `window` steps, and the run's accuracy is
//! the cosine of its angle to g (1: straight along g; 0 on average for a
//! random direction). A run is fragmented when the agents are no longer
//! one group (chains of neighbours closer than r_o at the end); Couzin
//! 2005 report the accuracy of the groups that stay together, so do we,
//! with the fraction fragmented.
//!
//! Every run has its own stream `stream_key(seed, point, run)` (point = the
//! (size, fraction) cell) and the runs are spread over rayon's threads:
//! the result does not depend on the number of threads.

use rand_xoshiro::Xoshiro256PlusPlus;
use rand_xoshiro::rand_core::SeedableRng;
use rayon::prelude::*;
use serde::Serialize;

use super::couzin::{Open, Shoal, ZoneParams};
use super::order::{centroid, clusters};
use super::states::{Space, Start, start};
use super::vector::{self, Vector};
use crate::error::SimError;

/// Settings of a leadership sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeadershipSettings {
    /// 2-D (default) or 3-D free space.
    pub space: Space,
    /// The model (Couzin 2005's by default).
    pub params: ZoneParams,
    /// The informed agents' weight omega (2005: 0.5), [0, 100].
    pub omega: f64,
    /// Group sizes N, each in 2..=1000.
    pub sizes: Vec<usize>,
    /// Fractions p of informed agents, each in [0, 1].
    pub fractions: Vec<f64>,
    /// Radius of the starting ball (units).
    pub start_radius: f64,
    /// Steps per run.
    pub steps: u64,
    /// Steps at the end over which the direction is measured, 1..=steps.
    pub window: u64,
    /// Runs per (N, p), 1..=10000.
    pub runs: u64,
    /// Master seed.
    pub seed: u64,
}

impl LeadershipSettings {
    /// Couzin 2005's sweep: N = 10, 50, 100, 200; p = 0 to 0.5; omega = 0.5.
    pub fn couzin2005(runs: u64, seed: u64) -> Self {
        Self {
            space: Space::Two,
            params: ZoneParams::couzin2005(),
            omega: 0.5,
            sizes: vec![10, 50, 100, 200],
            fractions: vec![0.0, 0.025, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5],
            start_radius: 0.0,
            steps: 1500,
            window: 500,
            runs,
            seed,
        }
    }

    /// The starting ball's radius for N agents: `start_radius`, or, when
    /// 0, a ball holding N agents at one per r_r^D (a cohesive group).
    pub fn radius(&self, n: usize) -> f64 {
        if self.start_radius > 0.0 {
            return self.start_radius;
        }
        let d = match self.space {
            Space::Two => 2.0,
            Space::Three => 3.0,
        };
        self.params.r_r * (n as f64).powf(1.0 / d) * 0.8
    }

    /// Checks every value.
    pub fn validate(&self) -> Result<(), SimError> {
        self.params.validate("")?;
        if !(self.omega.is_finite() && (0.0..=100.0).contains(&self.omega)) {
            return Err(SimError::param(
                "omega",
                format!("must be in [0, 100], got {}", self.omega),
            ));
        }
        if self.sizes.is_empty() || self.sizes.len() > 100 {
            return Err(SimError::param("sizes", "needs 1..=100 group sizes"));
        }
        if let Some(n) = self.sizes.iter().find(|n| !(2..=1000).contains(*n)) {
            return Err(SimError::param(
                "sizes",
                format!("each must be in 2..=1000, got {n}"),
            ));
        }
        if self.fractions.is_empty() || self.fractions.len() > 100 {
            return Err(SimError::param("fractions", "needs 1..=100 fractions"));
        }
        if let Some(p) = self
            .fractions
            .iter()
            .find(|p| !(p.is_finite() && (0.0..=1.0).contains(*p)))
        {
            return Err(SimError::param(
                "fractions",
                format!("each must be in [0, 1], got {p}"),
            ));
        }
        if !(self.start_radius.is_finite() && (0.0..=1e4).contains(&self.start_radius)) {
            return Err(SimError::param(
                "start_radius",
                "must be in [0, 1e4] (0: automatic)",
            ));
        }
        if !(1..=10_000_000).contains(&self.steps) || !(1..=self.steps).contains(&self.window) {
            return Err(SimError::param(
                "steps",
                "steps must be in 1..=1e7 and the window in 1..=steps",
            ));
        }
        if !(1..=10_000).contains(&self.runs) {
            return Err(SimError::param("runs", "must be in 1..=10000"));
        }
        Ok(())
    }

    /// Runs in the sweep (for progress bars).
    pub fn units(&self) -> u64 {
        (self.sizes.len() * self.fractions.len()) as u64 * self.runs
    }
}

/// One (N, p) cell of the sweep.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LeadershipPoint {
    /// Group size N.
    pub n: usize,
    /// Fraction informed p (as asked).
    pub fraction: f64,
    /// Informed agents, round(p N).
    pub informed: usize,
    /// Mean accuracy (cosine to g) over the runs that stayed one group
    /// (`None` if every run fragmented).
    pub accuracy: Option<f64>,
    /// Mean accuracy over every run.
    pub accuracy_all: f64,
    /// Fraction of runs that fragmented.
    pub fragmented: f64,
}

/// Number of informed agents for a fraction p of N: round(p N).
pub fn informed_count(n: usize, p: f64) -> usize {
    ((p * n as f64).round() as usize).min(n)
}

/// (accuracy, fragmented) of one run.
fn one_run<const D: usize>(
    s: &LeadershipSettings,
    n: usize,
    k: usize,
    rng: &mut Xoshiro256PlusPlus,
) -> Result<(f64, bool), SimError> {
    let mut agents = start::<D>(n, s.radius(n), Start::Random, rng);
    let g: Vector<D> = std::array::from_fn(|i| if i == 0 { 1.0 } else { 0.0 });
    for a in agents.iter_mut().take(k) {
        a.goal = Some(g);
    }
    let stream = rng.clone();
    let mut shoal = Shoal::new(s.params.clone(), s.omega, agents, stream)?;
    let mut c0 = centroid(&shoal.agents);
    for step in 0..s.steps {
        if step == s.steps - s.window {
            c0 = centroid(&shoal.agents);
        }
        shoal.step(&[], &Open);
    }
    let disp = vector::sub(&centroid(&shoal.agents), &c0);
    let acc = vector::unit(&disp).map_or(0.0, |u| vector::dot(&u, &g));
    let parts = clusters(&shoal.agents, s.params.r_o());
    Ok((acc, parts.len() > 1))
}

/// The sweep over group sizes and fractions (module documentation);
/// `progress` is called with 1 after each run. Cells in the order of
/// `sizes`, then `fractions`.
pub fn sweep(
    s: &LeadershipSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<LeadershipPoint>, SimError> {
    sweep_until(s, progress, &|| false)
}

/// [`sweep`], ending early with an error once `stop` returns true (checked
/// before every run). Without a stop the result is [`sweep`]'s, bit for
/// bit.
pub fn sweep_until(
    s: &LeadershipSettings,
    progress: &(dyn Fn(u64) + Sync),
    stop: &(dyn Fn() -> bool + Sync),
) -> Result<Vec<LeadershipPoint>, SimError> {
    s.validate()?;
    let cells: Vec<(usize, usize)> = (0..s.sizes.len())
        .flat_map(|a| (0..s.fractions.len()).map(move |b| (a, b)))
        .collect();
    let units: Vec<(usize, u64)> = (0..cells.len())
        .flat_map(|c| (0..s.runs).map(move |r| (c, r)))
        .collect();
    let results: Vec<(f64, bool)> = units
        .par_iter()
        .map(|&(c, run)| {
            if stop() {
                return Err(super::states::stopped());
            }
            let (a, b) = cells[c];
            let n = s.sizes[a];
            let k = informed_count(n, s.fractions[b]);
            let mut rng =
                Xoshiro256PlusPlus::seed_from_u64(shoal_seed::stream_key(s.seed, c as u64, run));
            let r = match s.space {
                Space::Two => one_run::<2>(s, n, k, &mut rng),
                Space::Three => one_run::<3>(s, n, k, &mut rng),
            };
            progress(1);
            r
        })
        .collect::<Result<_, _>>()?;
    Ok(results
        .chunks(s.runs as usize)
        .zip(&cells)
        .map(|(runs, &(a, b))| {
            let n = s.sizes[a];
            let whole: Vec<f64> = runs.iter().filter(|r| !r.1).map(|r| r.0).collect();
            LeadershipPoint {
                n,
                fraction: s.fractions[b],
                informed: informed_count(n, s.fractions[b]),
                accuracy: (!whole.is_empty())
                    .then(|| whole.iter().sum::<f64>() / whole.len() as f64),
                accuracy_all: runs.iter().map(|r| r.0).sum::<f64>() / runs.len() as f64,
                fragmented: runs.iter().filter(|r| r.1).count() as f64 / runs.len() as f64,
            }
        })
        .collect())
}
