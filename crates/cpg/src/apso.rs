//! Adaptive particle swarm optimization (section 3.2, eqs. 3.14-3.15), for
//! tuning gaits against any fitness: a simulator today, a real robot
//! tomorrow (std only).
//!
//! Each particle's fitness is the mean of `repeats` calls of the closure (5
//! in the thesis), so noisy measurements are averaged; the closure may
//! fail, and its error is returned unchanged ([`ApsoError::Fitness`]).
//!
//! Details the thesis leaves open, decided here (see `docs/cpg.md`):
//! * iteration 0 evaluates the initial swarm (uniform in the bounds,
//!   velocities uniform in +-`velocity_limit` x width); iterations
//!   n = 1..=M then move every particle with w = w0 - w0 n / M (eq. 3.15,
//!   w0 = 0.9, so w goes 0.825 .. 0) and re-evaluate: (M + 1) x particles x
//!   repeats calls in all (650 for the thesis's settings);
//! * velocities are clamped to +-`velocity_limit` x (hi - lo) per dimension
//!   and positions to the bounds (a particle hitting a bound stops there in
//!   that dimension);
//! * updates are synchronous: the global best is refreshed after every
//!   particle of an iteration has been evaluated.

use std::format;
use std::vec::Vec;

use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::error::CpgError;

/// Whether the fitness is maximized (a swimming speed) or minimized (a cost).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Goal {
    /// Larger is better (the thesis: forward speed).
    #[default]
    Maximize,
    /// Smaller is better.
    Minimize,
}

/// Largest swarm [`Apso::validate`] accepts (the thesis uses 10).
pub const MAX_PARTICLES: usize = 1 << 20;
/// Largest iteration count M [`Apso::validate`] accepts (the thesis uses 12).
pub const MAX_ITERATIONS: usize = 1 << 20;
/// Largest number of measurements per fitness (the thesis uses 5).
pub const MAX_REPEATS: usize = 1 << 20;
/// Largest number of search dimensions (the gait has 5).
pub const MAX_DIMENSIONS: usize = 1 << 16;

/// The settings of one APSO run (defaults: the thesis's values).
#[derive(Debug, Clone, PartialEq)]
pub struct Apso {
    /// Bounds (lo, hi) per dimension, lo < hi ("the spectrum of a particle").
    pub bounds: Vec<(f64, f64)>,
    /// Swarm size (thesis: 10).
    pub particles: usize,
    /// Maximum iteration M of eq. (3.15) (thesis: 12).
    pub iterations: usize,
    /// Cognitive coefficient c1 (thesis: 1.8).
    pub c1: f64,
    /// Social coefficient c2 (thesis: 2).
    pub c2: f64,
    /// Initial inertia w0 of eq. (3.15) (thesis: 0.9).
    pub w0: f64,
    /// Measurements averaged per fitness (thesis: 5).
    pub repeats: usize,
    /// Velocity bound as a fraction of each dimension's width (default 1).
    pub velocity_limit: f64,
    /// Maximize or minimize.
    pub goal: Goal,
    /// Seed of the random stream (Xoshiro256++, seeded by SplitMix64).
    pub seed: u64,
}

/// Fitness statistics of one iteration (Fig. 3.2a).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IterationRecord {
    /// Iteration n (0 = initial swarm).
    pub iteration: usize,
    /// Inertia weight used to move the swarm into this iteration (0 for n = 0).
    pub inertia: f64,
    /// Best fitness found so far (global best).
    pub best: f64,
    /// Mean fitness of the swarm's current positions.
    pub mean: f64,
}

/// The outcome of [`Apso::run`].
#[derive(Debug, Clone, PartialEq)]
pub struct ApsoResult {
    /// Best position found.
    pub best_position: Vec<f64>,
    /// Its (averaged) fitness.
    pub best_fitness: f64,
    /// Iteration at which it was found.
    pub best_iteration: usize,
    /// One record per iteration, 0..=M.
    pub history: Vec<IterationRecord>,
    /// Number of fitness calls made.
    pub evaluations: usize,
}

/// Errors of an APSO run: bad settings, a failing or non-finite fitness.
#[derive(Debug, thiserror::Error)]
pub enum ApsoError<E> {
    /// The settings are invalid.
    #[error(transparent)]
    Settings(#[from] CpgError),
    /// The fitness closure returned an error (propagated unchanged).
    #[error("fitness failed: {0}")]
    Fitness(E),
    /// The fitness returned NaN or an infinity.
    #[error("fitness returned a non-finite value {value} at {position:?}")]
    NonFinite {
        /// Where.
        position: Vec<f64>,
        /// What.
        value: f64,
    },
}

/// SplitMix64 step (the seeding generator of every random stream;
/// [`shoal_seed::splitmix64_next`]).
pub use shoal_seed::splitmix64_next as splitmix64;

/// The random stream of unit of work (`point`, `run`) under master `seed`
/// ([`shoal_seed::apso_seed_bytes`]).
pub fn stream(seed: u64, point: u64, run: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::from_seed(shoal_seed::apso_seed_bytes(seed, point, run))
}

impl Apso {
    /// The thesis's settings (10 particles, M = 12, c1 = 1.8, c2 = 2,
    /// w0 = 0.9, 5 repeats, maximize) over `bounds`, seed 0.
    pub fn new(bounds: Vec<(f64, f64)>) -> Self {
        Self {
            bounds,
            particles: 10,
            iterations: 12,
            c1: 1.8,
            c2: 2.0,
            w0: 0.9,
            repeats: 5,
            velocity_limit: 1.0,
            goal: Goal::Maximize,
            seed: 0,
        }
    }

    /// The inertia weight of eq. (3.15) at iteration n: w0 - w0 n / M.
    pub fn inertia(&self, n: usize) -> f64 {
        self.w0 - self.w0 * n as f64 / self.iterations as f64
    }

    /// Checks the settings.
    pub fn validate(&self) -> Result<(), CpgError> {
        let bad = |m: std::string::String| Err(CpgError::Apso(m));
        if self.bounds.is_empty() {
            return bad("at least one dimension is needed".into());
        }
        for (k, &(lo, hi)) in self.bounds.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return bad(format!(
                    "bounds of dimension {k} must be finite with lo < hi (got ({lo}, {hi}))"
                ));
            }
        }
        if self.particles == 0 || self.iterations == 0 || self.repeats == 0 {
            return bad("particles, iterations and repeats must be at least 1".into());
        }
        // The swarm and the history are allocated up front; sizes beyond
        // these limits would abort on allocation instead of failing here.
        for (name, v, max) in [
            ("particles", self.particles, MAX_PARTICLES),
            ("iterations", self.iterations, MAX_ITERATIONS),
            ("repeats", self.repeats, MAX_REPEATS),
            ("dimensions", self.bounds.len(), MAX_DIMENSIONS),
        ] {
            if v > max {
                return bad(format!("{name} = {v} exceeds the limit of {max}"));
            }
        }
        for (name, v) in [
            ("c1", self.c1),
            ("c2", self.c2),
            ("w0", self.w0),
            ("velocity_limit", self.velocity_limit),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(format!("{name} must be finite and non-negative (got {v})"));
            }
        }
        if self.velocity_limit == 0.0 {
            return bad("velocity_limit must be positive".into());
        }
        Ok(())
    }

    fn better(&self, a: f64, b: f64) -> bool {
        match self.goal {
            Goal::Maximize => a > b,
            Goal::Minimize => a < b,
        }
    }

    /// Runs the optimization with `fitness` (called `repeats` times per
    /// particle and iteration, in particle order; each result must be
    /// finite): [`Apso::search`] driven to its end, one call at a time.
    pub fn run<E, F>(&self, fitness: F) -> Result<ApsoResult, ApsoError<E>>
    where
        F: FnMut(&[f64]) -> Result<f64, E>,
    {
        self.search()?.run(fitness)
    }

    /// The optimization as a state machine, for callers that evaluate a
    /// whole iteration's particles at once (in parallel, on a cluster):
    /// [`ApsoSearch::positions`] gives the swarm to measure,
    /// [`ApsoSearch::tell`] takes the measurements, until
    /// [`ApsoSearch::result`]. The same settings give the same result as
    /// [`Apso::run`], bit for bit. The initial swarm is drawn here.
    pub fn search(&self) -> Result<ApsoSearch, CpgError> {
        self.validate()?;
        let d = self.bounds.len();
        let p = self.particles;
        let mut rng = stream(self.seed, 0, 0);
        let vmax: Vec<f64> = self
            .bounds
            .iter()
            .map(|(lo, hi)| self.velocity_limit * (hi - lo))
            .collect();
        let mut x = std::vec![0.0; p * d];
        let mut v = std::vec![0.0; p * d];
        for i in 0..p {
            for j in 0..d {
                let (lo, hi) = self.bounds[j];
                x[i * d + j] = lo + (hi - lo) * rng.random::<f64>();
                v[i * d + j] = vmax[j] * (2.0 * rng.random::<f64>() - 1.0);
            }
        }
        Ok(ApsoSearch {
            apso: self.clone(),
            rng,
            vmax,
            fx: std::vec![0.0; p],
            pbest: x.clone(),
            pbest_f: std::vec![0.0; p],
            x,
            v,
            gbest: std::vec![0.0; d],
            gbest_f: 0.0,
            best_iteration: 0,
            history: Vec::with_capacity(self.iterations + 1),
            evaluations: 0,
            iteration: 0,
        })
    }
}

impl ApsoError<core::convert::Infallible> {
    /// The same error for any fitness error type (this one has none).
    pub fn lift<E>(self) -> ApsoError<E> {
        match self {
            ApsoError::Settings(e) => ApsoError::Settings(e),
            ApsoError::NonFinite { position, value } => ApsoError::NonFinite { position, value },
            ApsoError::Fitness(never) => match never {},
        }
    }
}

/// An APSO run in progress (eqs. 3.14-3.15), made by [`Apso::search`]:
/// the swarm of the current iteration waits for its measurements.
#[derive(Debug, Clone)]
pub struct ApsoSearch {
    apso: Apso,
    rng: Xoshiro256PlusPlus,
    vmax: Vec<f64>,
    /// Positions of the current iteration, particle-major (p x d).
    x: Vec<f64>,
    v: Vec<f64>,
    fx: Vec<f64>,
    pbest: Vec<f64>,
    pbest_f: Vec<f64>,
    gbest: Vec<f64>,
    gbest_f: f64,
    best_iteration: usize,
    history: Vec<IterationRecord>,
    evaluations: usize,
    /// The iteration whose positions await measurement (> M: finished).
    iteration: usize,
}

impl ApsoSearch {
    /// Drives the search to its end with `fitness`, called `repeats` times
    /// per particle and iteration, one call at a time in particle order
    /// (what [`Apso::run`] does).
    pub fn run<E, F>(mut self, mut fitness: F) -> Result<ApsoResult, ApsoError<E>>
    where
        F: FnMut(&[f64]) -> Result<f64, E>,
    {
        let (d, repeats) = (self.apso.bounds.len(), self.apso.repeats);
        let mut measured = Vec::with_capacity(self.apso.particles * repeats);
        while let Some(x) = self.positions() {
            measured.clear();
            for position in x.chunks_exact(d) {
                for _ in 0..repeats {
                    let v = fitness(position).map_err(ApsoError::Fitness)?;
                    if !v.is_finite() {
                        return Err(ApsoError::NonFinite {
                            position: position.to_vec(),
                            value: v,
                        });
                    }
                    measured.push(v);
                }
            }
            self.tell(&measured).map_err(ApsoError::lift)?;
        }
        self.result()
            .ok_or_else(|| ApsoError::Settings(CpgError::Apso("the search did not finish".into())))
    }

    /// The settings of the search.
    pub fn settings(&self) -> &Apso {
        &self.apso
    }

    /// The iteration n whose swarm [`ApsoSearch::positions`] gives
    /// (0 = the initial swarm); M + 1 once finished.
    pub fn iteration(&self) -> usize {
        self.iteration
    }

    /// The positions to measure now, particle-major (`particles` rows of
    /// `bounds.len()` values); `None` once the search is finished.
    pub fn positions(&self) -> Option<&[f64]> {
        (self.iteration <= self.apso.iterations).then_some(&self.x[..])
    }

    /// Takes the measurements of the current swarm: `repeats` values per
    /// particle, particle-major (particle 0's repeats first), each finite;
    /// each particle's fitness is their mean. Updates the personal and
    /// global bests (synchronously, after the whole swarm), records the
    /// iteration and moves the swarm to the next one (eq. 3.14 with the
    /// inertia of eq. 3.15).
    pub fn tell(&mut self, measured: &[f64]) -> Result<(), ApsoError<core::convert::Infallible>> {
        let (p, d, repeats) = (
            self.apso.particles,
            self.apso.bounds.len(),
            self.apso.repeats,
        );
        if self.iteration > self.apso.iterations {
            return Err(ApsoError::Settings(CpgError::Apso(
                "the search is finished: nothing to measure".into(),
            )));
        }
        if measured.len() != p * repeats {
            return Err(ApsoError::Settings(CpgError::Apso(format!(
                "expected {} measurements ({p} particles x {repeats} repeats), got {}",
                p * repeats,
                measured.len()
            ))));
        }
        for (i, values) in measured.chunks_exact(repeats).enumerate() {
            let mut sum = 0.0;
            for &v in values {
                if !v.is_finite() {
                    return Err(ApsoError::NonFinite {
                        position: self.x[i * d..(i + 1) * d].to_vec(),
                        value: v,
                    });
                }
                sum += v;
            }
            self.fx[i] = sum / repeats as f64;
        }
        self.evaluations += p * repeats;
        let n = self.iteration;
        let mean = |f: &[f64]| f.iter().sum::<f64>() / f.len() as f64;
        if n == 0 {
            self.pbest_f.copy_from_slice(&self.fx);
            let mut g = 0;
            for i in 1..p {
                if self.apso.better(self.pbest_f[i], self.pbest_f[g]) {
                    g = i;
                }
            }
            self.gbest.copy_from_slice(&self.pbest[g * d..(g + 1) * d]);
            self.gbest_f = self.pbest_f[g];
            self.history.push(IterationRecord {
                iteration: 0,
                inertia: 0.0,
                best: self.gbest_f,
                mean: mean(&self.fx),
            });
        } else {
            for i in 0..p {
                if self.apso.better(self.fx[i], self.pbest_f[i]) {
                    self.pbest_f[i] = self.fx[i];
                    self.pbest[i * d..(i + 1) * d].copy_from_slice(&self.x[i * d..(i + 1) * d]);
                }
            }
            for i in 0..p {
                if self.apso.better(self.pbest_f[i], self.gbest_f) {
                    self.gbest_f = self.pbest_f[i];
                    self.gbest.copy_from_slice(&self.pbest[i * d..(i + 1) * d]);
                    self.best_iteration = n;
                }
            }
            self.history.push(IterationRecord {
                iteration: n,
                inertia: self.apso.inertia(n),
                best: self.gbest_f,
                mean: mean(&self.fx),
            });
        }
        self.iteration = n + 1;
        if self.iteration <= self.apso.iterations {
            self.advance();
        }
        Ok(())
    }

    /// Moves every particle into the next iteration (eq. 3.14).
    fn advance(&mut self) {
        let a = &self.apso;
        let d = a.bounds.len();
        let w = a.inertia(self.iteration);
        for i in 0..a.particles {
            for j in 0..d {
                let k = i * d + j;
                let r1 = self.rng.random::<f64>();
                let r2 = self.rng.random::<f64>();
                let mut vel = w * self.v[k]
                    + a.c1 * r1 * (self.pbest[k] - self.x[k])
                    + a.c2 * r2 * (self.gbest[j] - self.x[k]);
                vel = vel.clamp(-self.vmax[j], self.vmax[j]);
                let (lo, hi) = a.bounds[j];
                let mut pos = self.x[k] + vel;
                if pos < lo || pos > hi {
                    pos = pos.clamp(lo, hi);
                    vel = 0.0;
                }
                self.x[k] = pos;
                self.v[k] = vel;
            }
        }
    }

    /// The outcome, once every iteration is measured (`None` before).
    pub fn result(&self) -> Option<ApsoResult> {
        (self.iteration > self.apso.iterations).then(|| ApsoResult {
            best_position: self.gbest.clone(),
            best_fitness: self.gbest_f,
            best_iteration: self.best_iteration,
            history: self.history.clone(),
            evaluations: self.evaluations,
        })
    }
}
